/* Scripted bus partner of the loopback build of marv_fw (see marv_fw.h): the robot's drive and
 * hitch encoders, reduced to what the node needs to run its mission without a host, so that
 * its step-cost figures come from a realistic workload (a chain that moves as the commands
 * say keeps the path tracker in its local search, as in a real run). Every 20 ms it injects a
 * WHEEL_ODOM (the wheel ticks of a differential drive that follows the node's newest enabled
 * WHEEL_CMD, u and w clamped to the mission's limits as the drive does, through the paper's
 * first-order robot dynamics, eq. (12), with the mission's theta) and a HITCH
 * frame (the hitch angles of the kinematic chain driven by that tractor motion, Euler steps of
 * 4 ms, as encoder counts with the mission's zero offsets and signs), with their alive counters
 * and CRCs. Not the judge: the simulator (sim_host) is the plant that proves the controller;
 * this is a workload generator written apart from the core's chain model. */
#include <string.h>

#include "marv/marv_math.h"
#include "marv_can_hal.h"
#include "marv_fw.h"

#define SENSOR_PERIOD_US 20000u

typedef struct {
    uint64_t next_us;
    marv_real ticks_per_m;     /* (fixed point: ticks per mm) */
    marv_real v_left;          /* m/s commanded (0 when disabled) */
    marv_real v_right;         /* m/s commanded (0 when disabled) */
    marv_real rem_left;
    marv_real rem_right;
    uint32_t ticks_left;
    uint32_t ticks_right;
    uint8_t valid;
    uint8_t c_odom;
    uint8_t c_hitch;
    uint32_t injected;
    uint32_t refused;
    marv_real track;               /* the drive clamps u and w to its limits (0: none) */
    marv_real u_max;               /* the drive clamps u and w to its limits (0: none) */
    marv_real w_max;               /* the drive clamps u and w to its limits (0: none) */
    marv_real u_ref;               /* the drive's set-points (clamped) */
    marv_real w_ref;               /* the drive's set-points (clamped) */
    marv_real u;                   /* tractor velocities */
    marv_real w;                   /* tractor velocities */
    marv_real th[6];               /* eq. (12) model, theta1..6 */
    int n;
    marv_real L[MARV_MAX_TRAILERS + 1];
    marv_real Lh[MARV_MAX_TRAILERS + 1];
    marv_real gamma[MARV_MAX_TRAILERS + 1];
    int32_t zero[MARV_MAX_TRAILERS + 1];
    int32_t sign[MARV_MAX_TRAILERS + 1];
    int32_t res;
} partner;

static partner g_p;

#if !MARV_FIXED
/* An angle in turns (a / 2 pi: the float build's operations). */
static marv_real turns(marv_real a) { return a / MARV_TWO_PI; }
#endif

/* x times the 4-ms step (in fixed point a rounded division: 0.004 as Q16.16 is 262 LSB, 0.05 %
 * off, a bias that the hitch residual check of the node sees grow). */
static marv_real times_dt(marv_real x)
{
#if MARV_FIXED
    return marv_div(x, MARV_R(250.0), MARV_R(0.0));
#else
    return x * MARV_R(0.004);
#endif
}

/* mm/s on the bus -> m/s (in fixed point a rounded ratio: 0.001 has 66 LSB of Q16.16). */
static marv_real mm_to_m(int32_t mm)
{
#if MARV_FIXED
    return marv_div(marv_from_int(mm), MARV_R(1000.0), MARV_R(0.0));
#else
    return (marv_real)mm * MARV_R(0.001);
#endif
}

/* An angle in encoder counts, rounded: a / 2 pi * res (res up to 2^24; in fixed point one
 * 64-bit ratio, as res beyond 32767 counts is beyond Q16.16). */
static int32_t angle_counts(marv_real a, int32_t res)
{
#if MARV_FIXED
    const int64_t num = (int64_t)a.q * (int64_t)res; /* |a| <= 32768 rad: < 2^55 */
    const int64_t den = (int64_t)MARV_Q16_TWO_PI;
    const int64_t q = (num >= 0) ? ((num + (den / 2)) / den) : -((-num + (den / 2)) / den);
    return (q > 16777216) ? 16777216 : ((q < -16777216) ? -16777216 : (int32_t)q);
#else
    return marv_round_sat_i32(marv_mul(turns(a), marv_from_int(res)), -16777216, 16777216);
#endif
}

void marv_fw_partner_init(const marv_mission_params *m, uint64_t now_us)
{
    int i;
    const int n = m->chain.n_trailers;
    (void)memset(&g_p, 0, sizeof(g_p));
    g_p.next_us = now_us + SENSOR_PERIOD_US;
#if MARV_FIXED
    /* ticks per millimetre: the Pioneer's 125,000 ticks per metre are beyond Q16.16 */
    {
        /* ticks per revolution / 1000, split: the Pioneer's 76,600 are beyond Q16.16 too */
        const int32_t tpr = (int32_t)(m->calib.wheel_ticks_per_rev & 0x7FFFFFFFu);
        const marv_real per_mm_rev = marv_add(
            marv_from_int(tpr / 1000), marv_div(marv_from_int(tpr % 1000), MARV_R(1000.0),
                                                MARV_R(0.0)));
        g_p.ticks_per_m = marv_div(per_mm_rev, marv_mul(MARV_TWO_PI, m->chain.wheel_radius_m),
                                   MARV_R(0.0));
    }
#else
    g_p.ticks_per_m = marv_div(marv_from_int((int32_t)m->calib.wheel_ticks_per_rev),
                               marv_mul(MARV_TWO_PI, m->chain.wheel_radius_m), MARV_R(0.0));
#endif
    g_p.track = m->chain.track_m;
    g_p.u_max = m->limits.u_enabled ? m->limits.u_max_mps : MARV_R(0.0);
    g_p.w_max = m->limits.w_enabled ? m->limits.w_max_rps : MARV_R(0.0);
    g_p.ticks_left = 1000u;
    g_p.ticks_right = 1000u;
    g_p.n = n;
    for (i = 0; i < 6; ++i) {
        g_p.th[i] = m->theta[i];
    }
    g_p.res = (int32_t)m->calib.hitch_counts_per_rev;
    for (i = 1; i <= n && i <= (int)MARV_PROTO_HITCH_MAX; ++i) {
        /* the count at gamma = 0: the calibrated offset, in counts, modulo one revolution */
        int32_t z = angle_counts(m->calib.hitch_offset_rad[i], g_p.res) % g_p.res;
        if (z < 0) {
            z += g_p.res;
        }
        g_p.zero[i] = z;
        /* cppcheck-suppress misra-c2012-10.6 ; the operands are the int constants -1 and 1 (cppcheck types them signed char); the int32_t gets exactly -1 or 1 */
        g_p.sign[i] = m->calib.hitch_sign[i] < 0 ? -1 : 1;
        g_p.L[i] = m->chain.L[i];
        g_p.Lh[i - 1] = m->chain.Lh[i - 1];
        g_p.gamma[i] = m->start.gamma_rad[i];
        g_p.valid = (uint8_t)(g_p.valid | (1u << ((uint32_t)i - 1u)));
    }
}

/* The chain's hitch angles over dt: each trailer follows the hitch point Lh_{i-1} behind the
 * axle of the element ahead (velocity u_{i-1} along it, -w_{i-1} Lh_{i-1} across):
 * u_i = u_{i-1} cos g_i + w_{i-1} Lh_{i-1} sin g_i, w_i = (u_{i-1} sin g_i -
 * w_{i-1} Lh_{i-1} cos g_i) / L_i, g_i' = w_{i-1} - w_i. */
static void chain_step(void)
{
    marv_real u;
    marv_real w;
    int i;
    /* the robot, eq. (12): u' = (t3 w^2 - t4 u + u_ref) / t1, w' = (-t5 u w - t6 w + w_ref) / t2 */
    const marv_real du =
        marv_div(marv_add(marv_sub(marv_mul(marv_mul(g_p.th[2], g_p.w), g_p.w),
                                   marv_mul(g_p.th[3], g_p.u)),
                          g_p.u_ref),
                 g_p.th[0], MARV_R(0.0));
    const marv_real dw =
        marv_div(marv_add(marv_sub(marv_mul(marv_mul(marv_neg(g_p.th[4]), g_p.u), g_p.w),
                                   marv_mul(g_p.th[5], g_p.w)),
                          g_p.w_ref),
                 g_p.th[1], MARV_R(0.0));
    g_p.u = marv_add(g_p.u, times_dt(du));
    g_p.w = marv_add(g_p.w, times_dt(dw));
    g_p.v_left = marv_sub(g_p.u, marv_mul(marv_mul(MARV_R(0.5), g_p.w), g_p.track));
    g_p.v_right = marv_add(g_p.u, marv_mul(marv_mul(MARV_R(0.5), g_p.w), g_p.track));
    u = g_p.u;
    w = g_p.w;
    for (i = 1; i <= g_p.n; ++i) {
        marv_real s;
        marv_real c;
        marv_real ui;
        marv_real wi;
        marv_sincos(g_p.gamma[i], &s, &c);
        ui = marv_add(marv_mul(u, c), marv_mul(marv_mul(w, g_p.Lh[i - 1]), s));
        wi = marv_div(marv_sub(marv_mul(u, s), marv_mul(marv_mul(w, g_p.Lh[i - 1]), c)), g_p.L[i],
                      MARV_R(0.0));
        g_p.gamma[i] = marv_wrap_angle(marv_add(g_p.gamma[i], times_dt(marv_sub(w, wi))));
        u = ui;
        w = wi;
    }
}

static uint32_t hitch_count(int i)
{
    int32_t c = g_p.zero[i] + g_p.sign[i] * angle_counts(g_p.gamma[i], g_p.res);
    c %= g_p.res;
    if (c < 0) {
        c += g_p.res;
    }
    return (uint32_t)c;
}

static uint32_t partner_advance(uint32_t ticks, marv_real v, marv_real *rem)
{
#if MARV_FIXED
    /* in millimetres (ticks_per_m holds ticks per mm in fixed point) */
    const marv_real d =
        marv_add(marv_mul(times_dt(marv_mul(v, MARV_R(1000.0))), g_p.ticks_per_m), *rem);
#else
    const marv_real d = marv_add(marv_mul(times_dt(v), g_p.ticks_per_m), *rem);
#endif
    const int32_t whole = marv_round_sat_i32(d, -1000000, 1000000);
    *rem = marv_sub(d, marv_from_int(whole));
    return (ticks + (uint32_t)whole) & MARV_PROTO_TICKS_MASK;
}

static void inject(const marv_can_frame *f)
{
    marv_can_hal_frame hf;
    (void)memset(&hf, 0, sizeof(hf));
    hf.id = f->id;
    hf.dlc = f->len;
    (void)memcpy(hf.data, f->data, sizeof(hf.data));
    if (marv_can_emu_inject(&hf) == MARV_CAN_OK) {
        g_p.injected++;
    } else {
        g_p.refused++;
    }
}

void marv_fw_partner_poll(uint64_t now_us)
{
    while (now_us >= g_p.next_us) {
        marv_msg_wheel_odom od;
        marv_msg_hitch h;
        marv_can_frame f;
        int i;
        int sub;
        for (sub = 0; sub < 5; ++sub) {
            chain_step();
            g_p.ticks_left = partner_advance(g_p.ticks_left, g_p.v_left, &g_p.rem_left);
            g_p.ticks_right = partner_advance(g_p.ticks_right, g_p.v_right, &g_p.rem_right);
        }
        (void)memset(&od, 0, sizeof(od));
        od.left_ticks = g_p.ticks_left;
        od.right_ticks = g_p.ticks_right;
        od.drive_enabled = 1u;
        od.counter = g_p.c_odom;
        g_p.c_odom = marv_proto_counter_next(g_p.c_odom);
        if (marv_proto_pack_wheel_odom(&od, &f) == MARV_OK) {
            inject(&f);
        }
        (void)memset(&h, 0, sizeof(h));
        for (i = 1; i <= g_p.n && i <= (int)MARV_PROTO_HITCH_MAX; ++i) {
            h.count[i - 1] = hitch_count(i);
        }
        h.valid = g_p.valid;
        h.counter = g_p.c_hitch;
        g_p.c_hitch = marv_proto_counter_next(g_p.c_hitch);
        if (marv_proto_pack_hitch(&h, &f) == MARV_OK) {
            inject(&f);
        }
        g_p.next_us += SENSOR_PERIOD_US;
    }
}

void marv_fw_partner_on_tx(const marv_can_frame *f)
{
    marv_msg_wheel_cmd c;
    if (f->id == MARV_PROTO_ID_WHEEL_CMD && marv_proto_unpack_wheel_cmd(f, &c) == MARV_OK) {
        const marv_real vl = c.enable ? mm_to_m(c.left_mm_s) : MARV_R(0.0);
        const marv_real vr = c.enable ? mm_to_m(c.right_mm_s) : MARV_R(0.0);
        marv_real u = marv_mul(MARV_R(0.5), marv_add(vl, vr));
        marv_real w = marv_div(marv_sub(vr, vl), g_p.track, MARV_R(0.0));
        /* as the drive does: each of u and w clamped to its limit on its own */
        if (marv_gt(g_p.u_max, MARV_R(0.0))) {
            u = marv_clamp(u, marv_neg(g_p.u_max), g_p.u_max);
        }
        if (marv_gt(g_p.w_max, MARV_R(0.0))) {
            w = marv_clamp(w, marv_neg(g_p.w_max), g_p.w_max);
        }
        g_p.u_ref = u;
        g_p.w_ref = w;
    }
}

int marv_fw_partner_pending(void) { return 0; }

int marv_fw_partner_active(void) { return 1; }

void marv_fw_partner_stats(uint32_t *injected, uint32_t *refused)
{
    *injected = g_p.injected;
    *refused = g_p.refused;
}
