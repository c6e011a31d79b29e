/* marv_replay: the controller core on the microcontroller, fed the host's recorded inputs.
 *
 * A 10 Hz loop, woken every 1 ms by SysTick (the same shape as the robot's firmware: wait for
 * the 100 ms deadline, read inputs, step, write the command to the bus) that takes each step's
 * inputs from the recorded tables (marv_replay_data.h) instead of sensors, runs
 * marv_controller_step() with the same configuration and start as the host
 * (marv_controller_default_config(), the recorded start pose), and compares every output with
 * the host's. The inputs are replayed open loop, so a rounding difference in one step cannot
 * grow through the plant.
 *
 * Per step it also measures, outside the comparison:
 *  - clock ticks (the port's free-running counter, marv_port_clock()) spent in
 *    marv_controller_step() (instructions under qemu -icount);
 *  - the stack used by marv_controller_step() (painted stack, low-water mark after the call);
 * and it sends the wheel command as a CAN frame through the HAL (loopback emulator) and checks
 * that it comes back unchanged.
 *
 * Output through semihosting; exit status (SYS_EXIT_EXTENDED) per MARV_REPLAY_EXIT_*.
 * Comparison, per float channel c over the N steps k:
 *   max_abs_c = max_k |dev_k,c - host_k,c|,   fullscale_c = max_k |host_k,c|,
 *   rel_c = max_abs_c / fullscale_c   (normwise relative difference: the largest difference as
 *                                      a fraction of the channel's range over the run).
 * Normwise, because several channels cross zero (w0, wheel speeds in turns): a componentwise
 * |dev - host| / |host| divides by ~0 there and says nothing. The componentwise figure is
 * printed too, over the steps with |host| >= 10 % of full scale. The run fails when rel_c of
 * any of the MARV_RP_N_OUTPUTS output channels (commands, wheel speeds, gains) exceeds
 * MARV_REPLAY_REL_TOL, or any discrete output (return code, mode, faults, flags) differs; the
 * intermediate channels are reported, not judged (cross_track, a difference of two ~2 m
 * coordinates, carries an absolute error of one float ulp of the coordinates by construction).
 * Configure with -DMARV_REPLAY_VERBOSE=ON to print every step that differs.
 */
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "marv/marv_controller.h"
#include "marv/marv_math.h"
#include "marv_can_hal.h"
#include "marv_port.h"
#include "marv_replay_data.h"
#include "marv_semihost.h"

#ifndef MARV_REPLAY_REL_TOL
#define MARV_REPLAY_REL_TOL 1e-4f
#endif
#ifndef MARV_REPLAY_MAX_STEPS
#define MARV_REPLAY_MAX_STEPS 1200u
#endif
#if MARV_FIXED
#define MARV_REPLAY_CORE_TEXT ", fixed-point core (Q16.16)"
#else
#define MARV_REPLAY_CORE_TEXT ", soft float"
#endif
#ifndef MARV_CPU_NAME
#define MARV_CPU_NAME "?"
#endif

#define CAN_ID_WHEEL_CMD 0x120u /* demo identifier of this loopback check, not a protocol */

static marv_controller g_ctrl;

static float absf(float x) { return x < 0.0f ? -x : x; }

/* Configuration and start exactly as the recorder; returns the first failing code. */
static int __attribute__((noinline)) setup(void)
{
    marv_controller_config cfg;
    marv_pose tractor;
    marv_real gamma[MARV_MAX_TRAILERS + 1];
    int i;
    int rc = marv_controller_default_config(&cfg);
    if (rc != MARV_OK) {
        return rc;
    }
    tractor.x = marv_from_float(marv_replay_hdr.tractor_x);
    tractor.y = marv_from_float(marv_replay_hdr.tractor_y);
    tractor.psi = marv_from_float(marv_replay_hdr.tractor_psi);
    for (i = 0; i <= MARV_MAX_TRAILERS; ++i) {
        gamma[i] = marv_from_float(marv_replay_hdr.gamma[i]);
    }
    rc = marv_controller_init(&g_ctrl, &cfg, marv_replay_hdr.init_ms, &tractor, gamma, NULL,
                              NULL);
    if (rc != MARV_OK) {
        return rc;
    }
    return marv_controller_start(&g_ctrl);
}

static void fill_inputs(const marv_replay_input *r, marv_controller_inputs *in)
{
    int i;
    (void)memset(in, 0, sizeof(*in));
    in->ideal = 1;
    in->x0 = marv_from_float(r->x0);
    in->y0 = marv_from_float(r->y0);
    in->psi0 = marv_from_float(r->psi0);
    in->u0 = marv_from_float(r->u0);
    in->w0 = marv_from_float(r->w0);
    for (i = 0; i <= MARV_MAX_TRAILERS; ++i) {
        in->gamma[i] = marv_from_float(r->gamma[i]);
    }
}

static void pack_outputs(int rc, const marv_controller_outputs *out, marv_replay_output *o)
{
    o->rc = rc;
    o->mode = (uint32_t)out->mode;
    o->faults = out->faults;
    o->flags = (out->enable ? 1u : 0u) | (out->saturated ? 2u : 0u) |
               (out->gains_active ? 4u : 0u);
    o->f[MARV_RP_U0_CMD] = marv_to_float(out->u0_cmd);
    o->f[MARV_RP_W0_CMD] = marv_to_float(out->w0_cmd);
    o->f[MARV_RP_V_LEFT] = marv_to_float(out->v_left_mps);
    o->f[MARV_RP_V_RIGHT] = marv_to_float(out->v_right_mps);
    o->f[MARV_RP_K1] = marv_to_float(out->gains.K1);
    o->f[MARV_RP_KU] = marv_to_float(out->gains.ku);
    o->f[MARV_RP_KW] = marv_to_float(out->gains.kw);
    o->f[MARV_RP_U0_REF_K] = marv_to_float(out->u0_ref_k);
    o->f[MARV_RP_W0_REF_K] = marv_to_float(out->w0_ref_k);
    o->f[MARV_RP_UN_REF] = marv_to_float(out->uN_ref);
    o->f[MARV_RP_WN_REF] = marv_to_float(out->wN_ref);
    o->f[MARV_RP_XC] = marv_to_float(out->xc);
    o->f[MARV_RP_YC] = marv_to_float(out->yc);
    o->f[MARV_RP_CROSS] = marv_to_float(out->cross_track_m);
}

/* Wheel command as a CAN frame: two int16 in mm/s, little endian, then the mode. */
static int16_t to_mm(float v)
{
    float mm = v * 1000.0f;
    if (mm > 32767.0f) {
        mm = 32767.0f;
    } else if (mm < -32768.0f) {
        mm = -32768.0f;
    } else {
        /* in range: rounded below as it is */
    }
    return (int16_t)(mm < 0.0f ? mm - 0.5f : mm + 0.5f);
}

static int can_roundtrip(const marv_controller_outputs *out)
{
    marv_can_hal_frame tx;
    marv_can_hal_frame rx;
    const int16_t l = to_mm(marv_to_float(out->v_left_mps));
    const int16_t r = to_mm(marv_to_float(out->v_right_mps));
    int rc;
    (void)memset(&tx, 0, sizeof(tx));
    tx.id = CAN_ID_WHEEL_CMD;
    tx.dlc = 5u;
    tx.data[0] = (uint8_t)((uint16_t)l & 0xFFu);
    tx.data[1] = (uint8_t)((uint16_t)l >> 8);
    tx.data[2] = (uint8_t)((uint16_t)r & 0xFFu);
    tx.data[3] = (uint8_t)((uint16_t)r >> 8);
    tx.data[4] = (uint8_t)out->mode;
    rc = marv_can_send(&tx);
    if (rc != MARV_CAN_OK) {
        return rc;
    }
    rc = marv_can_receive(&rx, 1u);
    if (rc != MARV_CAN_OK) {
        return rc;
    }
    if (rx.id != tx.id || rx.dlc != tx.dlc || memcmp(rx.data, tx.data, tx.dlc) != 0) {
        return MARV_CAN_E_HW;
    }
    return MARV_CAN_OK;
}

/* Receive on an empty queue must time out, after at least the timeout. */
static int can_timeout_check(void)
{
    marv_can_hal_frame rx;
    const uint32_t t0 = marv_port_millis();
    const int rc = marv_can_receive(&rx, 5u);
    const uint32_t dt = marv_port_millis() - t0;
    return (rc == MARV_CAN_E_TIMEOUT && dt >= 5u && dt <= 6u) ? MARV_CAN_OK : MARV_CAN_E_HW;
}

static void sort_u32(uint32_t *a, uint32_t n)
{
    uint32_t i;
    uint32_t j;
    for (i = 1u; i < n; ++i) {
        const uint32_t v = a[i];
        for (j = i; j > 0u && a[j - 1u] > v; --j) {
            a[j] = a[j - 1u];
        }
        a[j] = v;
    }
}

static uint32_t clock_overhead(void)
{
    uint32_t best = 0xFFFFFFFFu;
    uint32_t i;
    for (i = 0u; i < 8u; ++i) {
        const uint64_t a = marv_port_clock();
        const uint64_t b = marv_port_clock();
        if ((uint32_t)(b - a) < best) {
            best = (uint32_t)(b - a);
        }
    }
    return best;
}

/* cppcheck-suppress misra-c2012-8.6 ; each image links exactly one main (marv_replay.elf replay_main.c, marv_fw*.elf fw_main.c, marv_slcan_echo.elf slcan_echo_main.c; firmware/port/cortex-m/CMakeLists.txt); cppcheck analyses all files as one program and sees three */
int main(void)
{
    static uint32_t step_ticks[MARV_REPLAY_MAX_STEPS]; /* static: too large for the stack */
    static const char *const names[MARV_RP_NF] = MARV_RP_NAMES;
    const uint32_t n = marv_replay_hdr.n_steps;
    marv_line ln;
    float fullscale[MARV_RP_NF];
    float max_abs[MARV_RP_NF];
    float cw_rel[MARV_RP_NF];
    uint32_t at_abs[MARV_RP_NF];
    float worst_rel_out = 0.0f;
    float worst_rel_all = 0.0f;
    uint32_t k;
    uint32_t c;
    uint32_t discrete = 0u;
    uint32_t identical = 0u;
    uint32_t stack_max = 0u;
    uint32_t late_max = 0u;
    uint32_t overhead;
    uint32_t spin_ticks;
    uint32_t first_bad = 0xFFFFFFFFu;
    int rc;
    int can_fail = 0;
    int code;
    uint32_t start_ms;
    uint32_t deadline;
    uint64_t t_a;
    uint64_t t_b;
    marv_can_config ccfg;

    marv_port_init();
    marv_line_clear(&ln);
    marv_line_str(&ln, "marv_replay: board " MARV_BOARD_NAME ", cpu " MARV_CPU_NAME
#if defined(__ARM_FP)
                       ", hard float (FPv4-SP)"
#else
                       MARV_REPLAY_CORE_TEXT
#endif
                       ", clock ");
    marv_line_u32(&ln, (uint32_t)MARV_BOARD_CPU_HZ);
    marv_line_str(&ln, " Hz");
    marv_line_flush(&ln);

    /* Calibration: 2 instructions per spin iteration; the difference of two runs cancels the
     * call overhead. Under qemu -icount shift=0 this prints 1e9 / MARV_BOARD_CPU_HZ. */
    spin_ticks = 0xFFFFFFFFu;
    for (k = 0u; k < 3u; ++k) { /* the smallest of three: a SysTick interrupt may land inside */
        uint32_t a;
        uint32_t b;
        t_a = marv_port_clock();
        marv_port_spin(20000u);
        t_b = marv_port_clock();
        a = (uint32_t)(t_b - t_a);
        t_a = marv_port_clock();
        marv_port_spin(120000u);
        t_b = marv_port_clock();
        b = (uint32_t)(t_b - t_a) - a; /* 200000 instructions */
        if (b < spin_ticks) {
            spin_ticks = b;
        }
    }
    overhead = clock_overhead();
    marv_line_str(&ln, "calibration: 200000 instructions = ");
    marv_line_u32(&ln, spin_ticks);
    marv_line_str(&ln, " ticks (");
    marv_line_f(&ln, spin_ticks > 0u ? 200000.0f / (float)spin_ticks : 0.0f, 2u);
    marv_line_str(&ln, " instructions per tick); clock read overhead ");
    marv_line_u32(&ln, overhead);
    marv_line_str(&ln, " ticks");
    marv_line_flush(&ln);

    marv_line_str(&ln, "sizeof(marv_controller) = ");
    marv_line_u32(&ln, (uint32_t)sizeof(marv_controller));
    marv_line_str(&ln, " bytes (host ");
    marv_line_u32(&ln, marv_replay_hdr.host_sizeof_controller);
    marv_line_str(&ln, "), stack region ");
    marv_line_u32(&ln, marv_port_stack_size());
    marv_line_str(&ln, " bytes");
    marv_line_flush(&ln);

    if (n == 0u) {
        marv_sh_write("no replay data linked (configure with -DMARV_REPLAY_DATA=<file.c>)\n");
        return MARV_REPLAY_EXIT_NO_DATA;
    }
    if (n > MARV_REPLAY_MAX_STEPS || marv_replay_hdr.max_trailers != (uint32_t)MARV_MAX_TRAILERS) {
        marv_sh_write("replay data does not fit this build (steps or MARV_MAX_TRAILERS)\n");
        return MARV_REPLAY_EXIT_INIT;
    }
    rc = setup();
    if (rc != MARV_OK) {
        marv_line_str(&ln, "controller set-up failed: ");
        marv_line_i32(&ln, rc);
        marv_line_flush(&ln);
        return MARV_REPLAY_EXIT_INIT;
    }
    (void)memset(&ccfg, 0, sizeof(ccfg));
    ccfg.bitrate = 500000u;
    ccfg.loopback = 1u;
    ccfg.filter_id = CAN_ID_WHEEL_CMD;
    ccfg.filter_mask = MARV_CAN_STD_ID_MAX;
    rc = marv_can_init(&ccfg);
    if (rc != MARV_CAN_OK || can_timeout_check() != MARV_CAN_OK) {
        marv_sh_write("CAN HAL init/timeout check failed\n");
        return MARV_REPLAY_EXIT_CAN;
    }

    for (c = 0u; c < (uint32_t)MARV_RP_NF; ++c) {
        fullscale[c] = 0.0f;
        for (k = 0u; k < n; ++k) {
            const float v = absf(marv_replay_out[k].f[c]);
            if (v > fullscale[c]) {
                fullscale[c] = v;
            }
        }
        max_abs[c] = 0.0f;
        cw_rel[c] = 0.0f;
        at_abs[c] = 0u;
    }

    start_ms = marv_port_millis();
    deadline = start_ms;
    for (k = 0u; k < n; ++k) {
        marv_controller_inputs in;
        marv_controller_outputs out;
        marv_replay_output dev;
        const marv_replay_output *host = &marv_replay_out[k];
        uintptr_t sp;
        uintptr_t low;
        uint64_t t0;
        uint64_t t1;
        uint32_t late;
        uint32_t used;
        int same = 1;

        /* 10 Hz: sleep until the next 100 ms deadline (woken every 1 ms by SysTick) */
        deadline += 100u;
        for (;;) {
            const uint32_t since = marv_port_millis() - deadline; /* modulo 2^32 */
            if ((int32_t)since >= 0) {
                break;
            }
            marv_port_idle();
        }
        late = marv_port_millis() - deadline;
        if (late > late_max) {
            late_max = late;
        }

        fill_inputs(&marv_replay_in[k], &in);
        (void)marv_port_stack_paint();
        sp = marv_port_sp();
        t0 = marv_port_clock();
        rc = marv_controller_step(&g_ctrl, marv_replay_in[k].now_ms, &in, &out);
        t1 = marv_port_clock();
        low = marv_port_stack_low_water();
        step_ticks[k] = (uint32_t)(t1 - t0) - overhead;
        used = (uint32_t)(sp - low);
        if (used > stack_max) {
            stack_max = used;
        }

        pack_outputs(rc, &out, &dev);
        if (dev.rc != host->rc || dev.mode != host->mode || dev.faults != host->faults ||
            dev.flags != host->flags) {
            if (discrete == 0u) {
                marv_line_str(&ln, "step ");
                marv_line_u32(&ln, k);
                marv_line_str(&ln, ": rc/mode/faults/flags ");
                marv_line_i32(&ln, dev.rc);
                marv_line_str(&ln, "/");
                marv_line_u32(&ln, dev.mode);
                marv_line_str(&ln, "/");
                marv_line_u32(&ln, dev.faults);
                marv_line_str(&ln, "/");
                marv_line_u32(&ln, dev.flags);
                marv_line_str(&ln, ", host ");
                marv_line_i32(&ln, host->rc);
                marv_line_str(&ln, "/");
                marv_line_u32(&ln, host->mode);
                marv_line_str(&ln, "/");
                marv_line_u32(&ln, host->faults);
                marv_line_str(&ln, "/");
                marv_line_u32(&ln, host->flags);
                marv_line_flush(&ln);
            }
            ++discrete;
            same = 0;
        }
        for (c = 0u; c < (uint32_t)MARV_RP_NF; ++c) {
            const float h = host->f[c];
            const float d = dev.f[c];
            float diff = absf(d - h);
            if (d != h) {
                same = 0;
            }
            if (d != d || h != h) {
                diff = (d != d && h != h) ? 0.0f : 3.0e38f;
            }
            if (diff > max_abs[c]) {
                max_abs[c] = diff;
                at_abs[c] = k;
            }
            if (absf(h) >= 0.1f * fullscale[c] && absf(h) > 0.0f && diff / absf(h) > cw_rel[c]) {
                cw_rel[c] = diff / absf(h);
            }
            if (c < (uint32_t)MARV_RP_N_OUTPUTS && diff > MARV_REPLAY_REL_TOL * fullscale[c] &&
                first_bad == 0xFFFFFFFFu) {
                first_bad = k;
            }
        }
        identical += (uint32_t)same;
#if defined(MARV_REPLAY_VERBOSE) && MARV_REPLAY_VERBOSE
        if (!same) {
            marv_line_str(&ln, "step ");
            marv_line_u32(&ln, k);
            for (c = 0u; c < (uint32_t)MARV_RP_NF; ++c) {
                if (dev.f[c] != host->f[c]) {
                    marv_line_str(&ln, " ");
                    marv_line_str(&ln, names[c]);
                    marv_line_str(&ln, "=");
                    marv_line_e(&ln, dev.f[c] - host->f[c]);
                }
            }
            marv_line_flush(&ln);
        }
#endif

        if (can_roundtrip(&out) != MARV_CAN_OK) {
            ++can_fail;
        }
    }

    marv_line_str(&ln, "replayed ");
    marv_line_u32(&ln, n);
    marv_line_str(&ln, " steps at 10 Hz in ");
    marv_line_u32(&ln, marv_port_millis() - start_ms);
    marv_line_str(&ln, " ms of clock time, worst start lateness ");
    marv_line_u32(&ln, late_max);
    marv_line_str(&ln, " ms; bit-identical steps ");
    marv_line_u32(&ln, identical);
    marv_line_str(&ln, "/");
    marv_line_u32(&ln, n);
    marv_line_flush(&ln);
    marv_sh_write("channel      max|dev-host| (step)  full scale  rel(normwise)  rel(|host|>=10%FS)\n");
    for (c = 0u; c < (uint32_t)MARV_RP_NF; ++c) {
        const float rel = fullscale[c] > 0.0f ? max_abs[c] / fullscale[c]
                                              : (max_abs[c] > 0.0f ? 3.0e38f : 0.0f);
        uint32_t pad;
        marv_line_str(&ln, names[c]);
        for (pad = ln.len; pad < 13u; ++pad) {
            marv_line_str(&ln, " ");
        }
        marv_line_e(&ln, max_abs[c]);
        marv_line_str(&ln, " (");
        marv_line_u32(&ln, at_abs[c]);
        marv_line_str(&ln, ")");
        for (pad = ln.len; pad < 38u; ++pad) {
            marv_line_str(&ln, " ");
        }
        marv_line_e(&ln, fullscale[c]);
        marv_line_str(&ln, "   ");
        marv_line_e(&ln, rel);
        marv_line_str(&ln, "      ");
        marv_line_e(&ln, cw_rel[c]);
        marv_line_str(&ln, c < (uint32_t)MARV_RP_N_OUTPUTS ? "" : "   (intermediate)");
        marv_line_flush(&ln);
        if (rel > worst_rel_all) {
            worst_rel_all = rel;
        }
        if (c < (uint32_t)MARV_RP_N_OUTPUTS && rel > worst_rel_out) {
            worst_rel_out = rel;
        }
    }

    {
        uint32_t med;
        uint32_t mx;
        uint32_t mn;
        uint32_t ipt_x100;
        uint32_t first;
        for (k = 0u; k < n; ++k) {
            if ((int32_t)step_ticks[k] < 0) {
                step_ticks[k] = 0u;
            }
        }
        first = step_ticks[0]; /* the first step initialises the path tracker (global search) */
        sort_u32(step_ticks, n);
        mn = step_ticks[0];
        med = step_ticks[n / 2u];
        mx = step_ticks[n - 1u];
        /* instructions per tick x 100, from the calibration (exact 4000 / 6250 under icount) */
        ipt_x100 = spin_ticks > 0u ? (20000000u + spin_ticks / 2u) / spin_ticks : 0u;
        marv_line_str(&ln, "marv_controller_step: ticks min/median/max ");
        marv_line_u32(&ln, mn);
        marv_line_str(&ln, "/");
        marv_line_u32(&ln, med);
        marv_line_str(&ln, "/");
        marv_line_u32(&ln, mx);
        marv_line_str(&ln, " (first step ");
        marv_line_u32(&ln, first);
        marv_line_str(&ln, "); stack ");
        marv_line_u32(&ln, stack_max);
        marv_line_str(&ln, " bytes (painted, incl. the call's own frame)");
        marv_line_flush(&ln);
        /* machine-readable summary for tools/bench_cross.py */
        marv_line_str(&ln, "BENCH cpu=" MARV_CPU_NAME " ticks_min=");
        marv_line_u32(&ln, mn);
        marv_line_str(&ln, " ticks_median=");
        marv_line_u32(&ln, med);
        marv_line_str(&ln, " ticks_max=");
        marv_line_u32(&ln, mx);
        marv_line_str(&ln, " ticks_first=");
        marv_line_u32(&ln, first);
        marv_line_str(&ln, " ticks_max_after_first=");
        marv_line_u32(&ln, n > 1u ? (mx == first ? step_ticks[n - 2u] : mx) : mx);
        marv_line_str(&ln, " cpu_hz=");
        marv_line_u32(&ln, (uint32_t)MARV_BOARD_CPU_HZ);
        marv_line_str(&ln, " insn_per_tick_x100=");
        marv_line_u32(&ln, ipt_x100);
        marv_line_str(&ln, " stack_step=");
        marv_line_u32(&ln, stack_max);
        marv_line_str(&ln, " sizeof_controller=");
        marv_line_u32(&ln, (uint32_t)sizeof(marv_controller));
        marv_line_str(&ln, " steps=");
        marv_line_u32(&ln, n);
        marv_line_flush(&ln);
        marv_line_str(&ln, "BENCH max_rel_outputs=");
        marv_line_e(&ln, worst_rel_out);
        marv_line_str(&ln, " max_rel_all=");
        marv_line_e(&ln, worst_rel_all);
        marv_line_str(&ln, " max_abs_u0_cmd=");
        marv_line_e(&ln, max_abs[MARV_RP_U0_CMD]);
        marv_line_str(&ln, " max_abs_w0_cmd=");
        marv_line_e(&ln, max_abs[MARV_RP_W0_CMD]);
        marv_line_str(&ln, " identical=");
        marv_line_u32(&ln, identical);
        marv_line_str(&ln, " discrete_mismatch=");
        marv_line_u32(&ln, discrete);
        marv_line_str(&ln, " can_fail=");
        marv_line_u32(&ln, (uint32_t)can_fail);
        marv_line_flush(&ln);
    }

    code = MARV_REPLAY_EXIT_OK;
    if (can_fail != 0) {
        code = MARV_REPLAY_EXIT_CAN;
    }
    if (worst_rel_out > MARV_REPLAY_REL_TOL) {
        code = MARV_REPLAY_EXIT_TOLERANCE;
    }
    if (discrete != 0u) {
        code = MARV_REPLAY_EXIT_DISCRETE;
    }
    marv_line_str(&ln, code == MARV_REPLAY_EXIT_OK ? "PASS" : "FAIL");
    marv_line_str(&ln, ": largest relative difference of the outputs ");
    marv_line_e(&ln, worst_rel_out);
    marv_line_str(&ln, " (tolerance ");
    marv_line_e(&ln, MARV_REPLAY_REL_TOL);
    marv_line_str(&ln, "), discrete mismatches ");
    marv_line_u32(&ln, discrete);
    marv_line_str(&ln, ", CAN loopback failures ");
    marv_line_u32(&ln, (uint32_t)can_fail);
    if (first_bad != 0xFFFFFFFFu) {
        marv_line_str(&ln, "; first step over tolerance ");
        marv_line_u32(&ln, first_bad);
    }
    marv_line_flush(&ln);
    return code;
}
