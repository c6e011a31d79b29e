/* marv_fw: the controller node on the microcontroller, a real CAN node.
 *
 * The same marv_node as the Linux program (firmware/include/marv/marv_node.h), the mission
 * compiled in (marv_fw_mission, generated at build time from the mission file given to CMake,
 * -DMARV_MISSION=FILE), the port's time base (microseconds from a free-running hardware counter
 * of the processor clock, marv_port.h; SysTick only wakes the loop every 1 ms) and the
 * CAN HAL (marv_can_hal.h): SLCAN over the board's UART (src/can_slcan.c) or, for tests, the
 * loopback emulator (src/can_emu.c, with a scripted drive and hitch encoder, src/fw_partner.c).
 *
 * The loop: take every frame the HAL has (to the node, with its receive time), poll the node
 * and send what it hands out, then sleep (WFI) until an interrupt: a UART byte or the 1-kHz
 * SysTick, after which the loop checks the node's next deadline.
 *
 * Figures (semihosting, a report every 5 s and at the end): control steps, the processor
 * clock ticks of each step (the sensor frames that completed its pair: SLCAN decoding and
 * marv_node_on_frame; the step in marv_node_poll; its frames out: packing, SLCAN formatting,
 * the UART queue) and of each whole control period (everything the processor did but sleep);
 * printed in nanoseconds of the processor clock, which under qemu -icount shift=0 are
 * executed instructions. The stack's high-water mark. The image ends (semihosting exit, status 0) when the mission is over; status 3 when
 * the mission was rejected, 4 when the bus could not be set up.
 */
#include <stdint.h>
#include <string.h>

#include "marv/marv_mission.h"
#include "marv/marv_math.h"
#include "marv/marv_node.h"
#include "marv_can_hal.h"
#include "marv_fw.h"
#include "marv_port.h"
#include "marv_semihost.h"

/* Figures are printed in nanoseconds of the processor clock (ticks * 1e9 / HZ: 40 ns per tick on
 * the 25-MHz MPS2, 62.5 on the 16-MHz nRF51). Under qemu -icount shift=0 one nanosecond is one
 * executed instruction (the loopback image's budget figures); in a real-time run it is
 * emulated time, whatever the host took. */
#define TICKS_TO_NS(t) marv_u64_div((uint64_t)(t) * 1000000000u, (uint32_t)MARV_BOARD_CPU_HZ)
#define STATS_EVERY_US 5000000u

/* A histogram of step costs for the percentiles: 128 bins of HIST_W ticks. */
#if defined(__ARM_ARCH_6M__)
#define HIST_W 64u /* 4,000 instructions on the 16-MHz nRF51 (soft float) */
#else
#define HIST_W 8u  /* 320 instructions on the 25-MHz MPS2 */
#endif
#define HIST_N 128u

typedef struct {
    uint32_t w; /* bin width, ticks (HIST_W for steps, 4 HIST_W for whole periods) */
    uint32_t n;
    uint32_t min;
    uint32_t max;
    uint64_t sum;
    uint16_t hist[HIST_N];
} cost_stats;

typedef struct {
    marv_node node;
    cost_stats step;
    cost_stats period;
    uint32_t odom_ticks;  /* receive cost of the newest sensor frames */
    uint32_t hitch_ticks;
    uint64_t period_busy; /* ticks busy since the last step */
    uint64_t sum_in;      /* the parts of the step figure, summed over steps */
    uint64_t sum_poll;
    uint64_t sum_out;
    uint32_t last_steps;
    uint32_t rx_frames;
    uint32_t rx_ignored;
    uint32_t tx_frames;
    uint32_t tx_busy;
    uint32_t tx_closed;
    uint32_t tx_dropped;
    uintptr_t stack_ref;
    uint8_t ended;
} fw_state;

static fw_state g_fw;

static uint64_t now_us(void) { return marv_port_micros(); }

/* The reports and the start-up run seldom: optimised for size (GCC's cold attribute), the
 * flash budget; the main loop keeps the build type's -O2. */
#if defined(__GNUC__)
#define FW_COLD __attribute__((cold, noinline))
#else
#define FW_COLD
#endif

static void cost_add(cost_stats *c, uint32_t ticks)
{
    uint32_t bin = ticks / c->w;
    if (c->n == 0u || ticks < c->min) {
        c->min = ticks;
    }
    if (ticks > c->max) {
        c->max = ticks;
    }
    c->n++;
    c->sum += ticks;
    if (bin >= HIST_N) {
        bin = HIST_N - 1u;
    }
    if (c->hist[bin] < 0xFFFFu) {
        c->hist[bin]++;
    }
}

/* Upper edge (instructions) of the bin holding the p-th percentile. */
FW_COLD static uint32_t cost_pct(const cost_stats *c, uint32_t p)
{
    uint32_t i;
    uint32_t acc = 0u;
    const uint32_t want = (c->n * p + 99u) / 100u;
    for (i = 0u; i < HIST_N; ++i) {
        acc += c->hist[i];
        if (acc >= want && want > 0u) {
            return (uint32_t)TICKS_TO_NS((i + 1u) * c->w);
        }
    }
    return (uint32_t)TICKS_TO_NS(c->max);
}

static uint32_t mean_ns(uint64_t sum_ticks, uint32_t n)
{
    return n ? (uint32_t)marv_u64_div(TICKS_TO_NS(sum_ticks), n) : 0u;
}

FW_COLD static void put_cost(marv_line *l, const char *name, const cost_stats *c)
{
    marv_line_str(l, " ");
    marv_line_str(l, name);
    marv_line_str(l, "_ns_mean=");
    marv_line_u32(l, mean_ns(c->sum, c->n));
    marv_line_str(l, " ");
    marv_line_str(l, name);
    marv_line_str(l, "_ns_p50=");
    marv_line_u32(l, cost_pct(c, 50u));
    marv_line_str(l, " ");
    marv_line_str(l, name);
    marv_line_str(l, "_ns_p99=");
    marv_line_u32(l, cost_pct(c, 99u));
    marv_line_str(l, " ");
    marv_line_str(l, name);
    marv_line_str(l, "_ns_max=");
    marv_line_u32(l, (uint32_t)TICKS_TO_NS(c->max));
}

FW_COLD static void report(const char *kind)
{
    marv_line l;
    const marv_node_status *st = marv_node_get_status(&g_fw.node);
    const marv_proto_rx_stats *od = marv_node_rx_stats(&g_fw.node, 0);
    const marv_proto_rx_stats *hi = marv_node_rx_stats(&g_fw.node, 1);
    const marv_controller_outputs *o = marv_node_last_outputs(&g_fw.node);
    marv_can_stats cs;
    marv_can_get_stats(&cs);
    marv_line_clear(&l);
    marv_line_str(&l, "marv_fw: ");
    marv_line_str(&l, kind);
#if MARV_FIXED
    marv_line_str(&l, ": board=" MARV_BOARD_NAME " cpu=" MARV_CPU_NAME " core=fixed steps=");
#else
    marv_line_str(&l, ": board=" MARV_BOARD_NAME " cpu=" MARV_CPU_NAME " core=float steps=");
#endif
    marv_line_u32(&l, st->steps);
    marv_line_str(&l, " state=");
    marv_line_u32(&l, (uint32_t)st->state);
    marv_line_str(&l, " mode=");
    marv_line_u32(&l, o != NULL ? (uint32_t)o->mode : 0u);
    marv_line_str(&l, " faults=");
    marv_line_u32(&l, o != NULL ? o->faults : 0u);
    marv_line_str(&l, " stop=");
    marv_line_u32(&l, st->stop_latched);
    marv_line_flush(&l);
    marv_line_str(&l, "marv_fw: ");
    marv_line_str(&l, kind);
    marv_line_str(&l, ": odom_ok=");
    marv_line_u32(&l, od->accepted);
    marv_line_str(&l, " odom_missed=");
    marv_line_u32(&l, od->missed);
    marv_line_str(&l, " odom_bad_crc=");
    marv_line_u32(&l, od->bad_crc);
    marv_line_str(&l, " hitch_ok=");
    marv_line_u32(&l, hi->accepted);
    marv_line_str(&l, " hitch_missed=");
    marv_line_u32(&l, hi->missed);
    marv_line_str(&l, " skipped_periods=");
    marv_line_u32(&l, st->skipped_periods);
    marv_line_str(&l, " sync_timeouts=");
    marv_line_u32(&l, st->sync_timeouts);
    marv_line_flush(&l);
    marv_line_str(&l, "marv_fw: ");
    marv_line_str(&l, kind);
    marv_line_str(&l, ": rx_frames=");
    marv_line_u32(&l, g_fw.rx_frames);
    marv_line_str(&l, " tx_frames=");
    marv_line_u32(&l, g_fw.tx_frames);
    marv_line_str(&l, " tx_busy=");
    marv_line_u32(&l, g_fw.tx_busy);
    marv_line_str(&l, " tx_closed=");
    marv_line_u32(&l, g_fw.tx_closed);
    marv_line_str(&l, " rx_overruns=");
    marv_line_u32(&l, cs.overruns);
    marv_line_str(&l, " hitch_bad_crc=");
    marv_line_u32(&l, hi->bad_crc);
    marv_line_flush(&l);
    if (marv_fw_partner_active() != 0) {
        uint32_t injected = 0u;
        uint32_t refused = 0u;
        marv_fw_partner_stats(&injected, &refused);
        marv_line_str(&l, "marv_fw: ");
        marv_line_str(&l, kind);
        marv_line_str(&l, ": partner_injected=");
        marv_line_u32(&l, injected);
        marv_line_str(&l, " partner_refused=");
        marv_line_u32(&l, refused);
        marv_line_flush(&l);
    }
    marv_line_str(&l, "marv_fw: ");
    marv_line_str(&l, kind);
    marv_line_str(&l, ": cpu_hz=");
    marv_line_u32(&l, (uint32_t)MARV_BOARD_CPU_HZ);
    put_cost(&l, "step", &g_fw.step);
    marv_line_flush(&l);
    marv_line_str(&l, "marv_fw: ");
    marv_line_str(&l, kind);
    marv_line_str(&l, ": step_in_ns_mean=");
    marv_line_u32(&l, mean_ns(g_fw.sum_in, g_fw.step.n));
    marv_line_str(&l, " step_node_ns_mean=");
    marv_line_u32(&l, mean_ns(g_fw.sum_poll, g_fw.step.n));
    marv_line_str(&l, " step_out_ns_mean=");
    marv_line_u32(&l, mean_ns(g_fw.sum_out, g_fw.step.n));
    marv_line_flush(&l);
    marv_line_str(&l, "marv_fw: ");
    marv_line_str(&l, kind);
    marv_line_str(&l, ":");
    put_cost(&l, "period", &g_fw.period);
    marv_line_str(&l, " stack_bytes=");
    marv_line_u32(&l, (uint32_t)(g_fw.stack_ref - marv_port_stack_low_water()));
    marv_line_str(&l, " stack_size=");
    marv_line_u32(&l, marv_port_stack_size());
    marv_line_flush(&l);
}

FW_COLD static int configure(marv_node_config *cfg)
{
    int rc = marv_node_default_config(cfg);
    if (rc == MARV_OK) {
        rc = marv_mission_controller_config(&marv_fw_mission, &cfg->ctrl);
    }
    if (rc == MARV_OK) {
        rc = marv_mission_start_pose(&marv_fw_mission, &cfg->ctrl, &cfg->start_tractor,
                                     cfg->start_gamma);
    }
    if (rc == MARV_OK) {
        rc = marv_node_fit_sync(cfg); /* the sync window for the mission's period */
    }
    if (rc == MARV_OK) {
        /* the mission's duration and one more second, as the Linux program */
        rc = marv_node_steps_for(marv_add(marv_fw_mission.duration_s, MARV_R(1.0)), cfg->ctrl.period_ms,
                                 &cfg->max_steps);
    }
    return rc;
}

/* Hands every waiting frame to the node (the receive cost of the newest sensor frames is kept
 * for the step figure). */
static void receive_all(void)
{
    for (;;) {
        marv_can_hal_frame hf;
        marv_can_frame f;
        uint64_t t0_us;
        const uint64_t t0 = marv_port_clock_us(&t0_us);
        int rc;
        if (marv_can_receive(&hf, 0u) != MARV_CAN_OK) {
            return;
        }
        g_fw.rx_frames++;
        if (hf.extended || hf.rtr) {
            g_fw.rx_ignored++;
            continue;
        }
        f.id = hf.id;
        f.len = hf.dlc;
        (void)memcpy(f.data, hf.data, sizeof(f.data));
        rc = marv_node_on_frame(&g_fw.node, &f, t0_us);
        if (rc == MARV_OK) {
            const uint32_t cost = (uint32_t)(marv_port_clock() - t0);
            if (f.id == MARV_PROTO_ID_WHEEL_ODOM) {
                g_fw.odom_ticks = cost;
            } else if (f.id == MARV_PROTO_ID_HITCH) {
                g_fw.hitch_ticks = cost;
            } else {
                /* a frame of no sensor: its receive cost is not part of a step */
            }
        }
    }
}

static void send_all(const marv_can_frame *out, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        marv_can_hal_frame hf;
        int rc;
        (void)memset(&hf, 0, sizeof(hf));
        hf.id = out[i].id;
        hf.dlc = out[i].len;
        (void)memcpy(hf.data, out[i].data, sizeof(hf.data));
        rc = marv_can_send(&hf);
        if (rc == MARV_CAN_OK) {
            g_fw.tx_frames++;
        } else if (rc == MARV_CAN_E_BUSY) {
            g_fw.tx_busy++;
        } else if (rc == MARV_CAN_E_CLOSED) {
            g_fw.tx_closed++; /* nobody opened the line yet */
        } else {
            g_fw.tx_dropped++;
        }
    }
}

/* cppcheck-suppress misra-c2012-8.6 ; each image links exactly one main (marv_fw*.elf fw_main.c, marv_replay.elf replay_main.c, marv_slcan_echo.elf slcan_echo_main.c; firmware/port/cortex-m/CMakeLists.txt); cppcheck analyses all files as one program and sees three */
int main(void)
{
    /* The node's configuration is needed once, at init: not on the stack (it is ~0.8 kB). */
    static marv_node_config cfg;
    marv_can_config cc;
    uint64_t next_report;
    int rc;

    marv_port_init();
    g_fw.stack_ref = marv_port_stack_paint();
    g_fw.step.w = HIST_W;
    g_fw.period.w = 4u * HIST_W;
    rc = configure(&cfg);
    if (rc == MARV_OK) {
        rc = marv_node_init(&g_fw.node, &cfg, now_us());
    }
    if (rc != MARV_OK) {
        marv_line l;
        marv_line_clear(&l);
        marv_line_str(&l, "marv_fw: the mission was rejected (code ");
        marv_line_i32(&l, rc);
        marv_line_str(&l, ")");
        marv_line_flush(&l);
        return MARV_FW_EXIT_MISSION;
    }
    (void)memset(&cc, 0, sizeof(cc));
    cc.bitrate = 500000u;
    cc.filter_id = 0u;
    cc.filter_mask = 0u; /* every frame: the node tells its own from others' */
    rc = marv_can_init(&cc);
    if (rc != MARV_CAN_OK) {
        marv_line l;
        marv_line_clear(&l);
        marv_line_str(&l, "marv_fw: the CAN HAL did not start (code ");
        marv_line_i32(&l, rc);
        marv_line_str(&l, ")");
        marv_line_flush(&l);
        return MARV_FW_EXIT_BUS;
    }
    marv_fw_partner_init(&marv_fw_mission, now_us());
    marv_sh_write("marv_fw: running (board " MARV_BOARD_NAME ", cpu " MARV_CPU_NAME ")\n");
    next_report = now_us() + STATS_EVERY_US;
    for (;;) {
        marv_can_frame out[MARV_NODE_OUTBOX];
        uint64_t next = 0u;
        uint64_t t_poll_us;
        uint64_t t_done_us;
        uint64_t t_wake;
        uint64_t t_poll;
        uint64_t t_sent;
        uint64_t t_done;
        const marv_node_status *st = marv_node_get_status(&g_fw.node);
        int n;
        int i;
        /* the loopback partner's frames first, outside the measured work (not the node's) */
        marv_fw_partner_poll(marv_port_micros());
        t_wake = marv_port_clock();
        receive_all();
        t_poll = marv_port_clock_us(&t_poll_us);
        n = marv_node_poll(&g_fw.node, t_poll_us, out, MARV_NODE_OUTBOX, &next);
        t_sent = marv_port_clock();
        if (n > 0) {
            send_all(out, n);
        }
        t_done = marv_port_clock_us(&t_done_us);
        for (i = 0; i < n; ++i) {
            marv_fw_partner_on_tx(&out[i]); /* the loopback partner's work is not the node's */
        }
        g_fw.period_busy += t_done - t_wake;
        if (st->steps != g_fw.last_steps) {
            /* a step ran: its pair in, the step (with packing its frames), its frames out */
            const uint32_t in = g_fw.odom_ticks + g_fw.hitch_ticks;
            cost_add(&g_fw.step, (uint32_t)(t_done - t_poll) + in);
            g_fw.sum_in += in;
            g_fw.sum_poll += t_sent - t_poll;
            g_fw.sum_out += t_done - t_sent;
            if (g_fw.last_steps > 0u) {
                cost_add(&g_fw.period, (uint32_t)g_fw.period_busy);
            }
            g_fw.period_busy = 0u;
            g_fw.last_steps = st->steps;
        }
        if (marv_node_finished(&g_fw.node) && !g_fw.ended) {
            const marv_controller_outputs *o = marv_node_last_outputs(&g_fw.node);
            const uint32_t t_end = marv_port_millis();
            g_fw.ended = 1u;
            /* the end frames out of the transmit queue before anything else (at most 200 ms) */
            while (marv_can_tx_pending() > 0u && marv_port_millis() - t_end < 200u) {
                marv_port_idle();
            }
            report("end");
#if !defined(MARV_NO_SEMIHOSTING)
            /* under qemu the image ends here (exit status through semihosting); the loopback
             * build checks itself: the mission ran without a controller fault */
            if (marv_fw_partner_active() && (o == NULL || o->faults != 0u)) {
                return MARV_FW_EXIT_FAULT;
            }
            return MARV_FW_EXIT_OK;
#else
            /* on a board the node stays on the bus: STOPPED heartbeats, the drive stopped */
            (void)o;
#endif
        }
        if (t_done_us >= next_report) {
            report("stats");
            next_report += STATS_EVERY_US;
        }
        /* sleep until an interrupt: a received byte or frame, or the next SysTick (1 ms). With
         * interrupts masked around the check, one that arrives after it still ends the WFI
         * (a masked pending interrupt wakes the core; its handler runs after cpsie). */
        marv_port_irq_disable();
        if (next > marv_port_micros() && marv_can_rx_pending() == 0u &&
            !marv_fw_partner_pending()) {
            marv_port_idle();
        }
        marv_port_irq_enable();
    }
}
