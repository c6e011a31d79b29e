/* Scripted bus partner of the loopback build of marv_fw (see marv_fw.h): the robot's drive and
 * hitch encoders, reduced to what the node needs to run its mission without a host. Every
 * 20 ms it injects a WHEEL_ODOM (the wheel ticks of an ideal differential drive that follows
 * the node's newest enabled WHEEL_CMD) and a HITCH frame (every hitch at its calibrated zero:
 * the trailers straight) into the CAN emulator's receive queue, with their alive counters and
 * CRCs. Open loop in the trailers, so not a plant model: the simulator (sim_host) is the plant;
 * this only gives the node realistic work for its step-cost figures. */
#include <string.h>

#include "marv/marv_math.h"
#include "marv_can_hal.h"
#include "marv_fw.h"

#define SENSOR_PERIOD_US 20000u

typedef struct {
    uint64_t next_us;
    marv_real ticks_per_m;
    marv_real v_left, v_right; /* m/s commanded (0 when disabled) */
    marv_real rem_left, rem_right;
    uint32_t ticks_left, ticks_right;
    uint32_t hitch[MARV_PROTO_HITCH_MAX];
    uint8_t valid;
    uint8_t c_odom, c_hitch;
    uint32_t injected, refused;
    marv_real track, u_max, w_max; /* the drive clamps u and w to its limits (0: none) */
} partner;

static partner g_p;

void marv_fw_partner_init(const marv_mission_params *m, uint64_t now_us)
{
    int i;
    const int n = m->chain.n_trailers;
    const marv_real res = (marv_real)m->calib.hitch_counts_per_rev;
    memset(&g_p, 0, sizeof(g_p));
    g_p.next_us = now_us + SENSOR_PERIOD_US;
    g_p.ticks_per_m = marv_div((marv_real)m->calib.wheel_ticks_per_rev,
                               MARV_TWO_PI * m->chain.wheel_radius_m, MARV_R(0.0));
    g_p.track = m->chain.track_m;
    g_p.u_max = m->limits.u_enabled ? m->limits.u_max_mps : MARV_R(0.0);
    g_p.w_max = m->limits.w_enabled ? m->limits.w_max_rps : MARV_R(0.0);
    g_p.ticks_left = 1000u;
    g_p.ticks_right = 1000u;
    for (i = 1; i <= n && i <= (int)MARV_PROTO_HITCH_MAX; ++i) {
        /* the count at gamma = 0: the calibrated offset, in counts, modulo one revolution */
        int32_t z = marv_round_sat_i32(m->calib.hitch_offset_rad[i] / MARV_TWO_PI * res,
                                       -16777216, 16777216);
        const int32_t r = (int32_t)m->calib.hitch_counts_per_rev;
        z %= r;
        if (z < 0) {
            z += r;
        }
        g_p.hitch[i - 1] = (uint32_t)z;
        g_p.valid = (uint8_t)(g_p.valid | (1u << (i - 1)));
    }
}

static uint32_t advance(uint32_t ticks, marv_real v, marv_real *rem)
{
    const marv_real d = v * MARV_R(0.02) * g_p.ticks_per_m + *rem;
    const int32_t whole = marv_round_sat_i32(d, -1000000, 1000000);
    *rem = d - (marv_real)whole;
    return (ticks + (uint32_t)whole) & MARV_PROTO_TICKS_MASK;
}

static void inject(const marv_can_frame *f)
{
    marv_can_hal_frame hf;
    memset(&hf, 0, sizeof(hf));
    hf.id = f->id;
    hf.dlc = f->len;
    memcpy(hf.data, f->data, sizeof(hf.data));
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
        g_p.ticks_left = advance(g_p.ticks_left, g_p.v_left, &g_p.rem_left);
        g_p.ticks_right = advance(g_p.ticks_right, g_p.v_right, &g_p.rem_right);
        memset(&od, 0, sizeof(od));
        od.left_ticks = g_p.ticks_left;
        od.right_ticks = g_p.ticks_right;
        od.drive_enabled = 1u;
        od.counter = g_p.c_odom;
        g_p.c_odom = marv_proto_counter_next(g_p.c_odom);
        if (marv_proto_pack_wheel_odom(&od, &f) == MARV_OK) {
            inject(&f);
        }
        memset(&h, 0, sizeof(h));
        memcpy(h.count, g_p.hitch, sizeof(h.count));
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
        const marv_real vl = c.enable ? (marv_real)c.left_mm_s * MARV_R(0.001) : MARV_R(0.0);
        const marv_real vr = c.enable ? (marv_real)c.right_mm_s * MARV_R(0.001) : MARV_R(0.0);
        marv_real u = MARV_R(0.5) * (vl + vr);
        marv_real w = marv_div(vr - vl, g_p.track, MARV_R(0.0));
        /* as the drive does: each of u and w clamped to its limit on its own */
        if (g_p.u_max > MARV_R(0.0)) {
            u = marv_clamp(u, -g_p.u_max, g_p.u_max);
        }
        if (g_p.w_max > MARV_R(0.0)) {
            w = marv_clamp(w, -g_p.w_max, g_p.w_max);
        }
        g_p.v_left = u - MARV_R(0.5) * w * g_p.track;
        g_p.v_right = u + MARV_R(0.5) * w * g_p.track;
    }
}

int marv_fw_partner_pending(void) { return 0; }

int marv_fw_partner_active(void) { return 1; }
