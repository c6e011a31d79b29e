/* Unit tests of marv_node, driven by CAN frames only: a scripted drive and hitch encoder
 * (WHEEL_ODOM and HITCH every 20 ms, packed with the protocol's own packers) and a virtual
 * clock. The expectations are the schedule worked out by hand from the rules in marv_node.h
 * (lock on the second sensor pair, step k at the first fresh pair after epoch + k P - lead, at
 * the latest at + 25 ms), the protocol's frame contents, and, for the command values, an
 * identity: the node's WHEEL_CMD is the command of a marv_controller stepped directly with the
 * same counters and sample times. */
#include <check.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#include "marv/marv_node.h"
#include "test_util.h"

#define MS 1000u
#define MAX_EV 4096
#define MAX_OUT 8192

/* ----------------------------------------------------------------- the scripted bus */
typedef struct {
    uint64_t t;
    marv_can_frame f;
} ev;

typedef struct {
    uint64_t t;
    marv_can_frame f;
} out_rec;

static ev g_ev[MAX_EV];
static int g_nev, g_iev;
static out_rec g_out[MAX_OUT];
static int g_nout;
static uint64_t g_now;
static int g_rc_last[MAX_EV]; /* on_frame's return code of each event */

static void bus_reset(void)
{
    g_nev = g_iev = g_nout = 0;
    g_now = 0u;
}

static void add_frame(uint64_t t, const marv_can_frame *f)
{
    int i = g_nev;
    ck_assert_int_lt(g_nev, MAX_EV);
    /* keep the events sorted by time (stable) */
    while (i > 0 && g_ev[i - 1].t > t) {
        g_ev[i] = g_ev[i - 1];
        --i;
    }
    g_ev[i].t = t;
    g_ev[i].f = *f;
    g_nev++;
}

/* The vehicle of the script: both wheels at v m/s (straight), hitches at their zero count. */
#define TICKS_PER_REV 76600.0
#define WHEEL_R 0.0975
static uint32_t ticks_at(double v, uint64_t t_us, uint32_t base)
{
    const double metres = v * (double)t_us * 1e-6;
    const double ticks = metres / (2.0 * M_PI * WHEEL_R) * TICKS_PER_REV;
    return (base + (uint32_t)(int64_t)llround(ticks)) & MARV_PROTO_TICKS_MASK;
}

typedef struct {
    double v;                 /* wheel speed m/s */
    uint32_t base_ticks;
    uint8_t c_odom, c_hitch;  /* alive counters */
    uint8_t hitch_valid;      /* valid bits sent */
    uint8_t estop;
    uint8_t cmd_timeout;      /* the drive reports its command timeout */
} script;

static void script_init(script *s, double v)
{
    memset(s, 0, sizeof(*s));
    s->v = v;
    s->hitch_valid = 0x3u;
}

static marv_can_frame odom_frame(script *s, uint64_t t_sample)
{
    marv_msg_wheel_odom od;
    marv_can_frame f;
    memset(&od, 0, sizeof(od));
    od.left_ticks = od.right_ticks = ticks_at(s->v, t_sample, s->base_ticks);
    od.drive_enabled = 1u;
    od.estop = s->estop;
    od.cmd_timeout = s->cmd_timeout;
    od.counter = s->c_odom;
    s->c_odom = marv_proto_counter_next(s->c_odom);
    ck_assert_int_eq(marv_proto_pack_wheel_odom(&od, &f), MARV_OK);
    return f;
}

static marv_can_frame hitch_frame(script *s)
{
    marv_msg_hitch h;
    marv_can_frame f;
    memset(&h, 0, sizeof(h));
    h.valid = s->hitch_valid;
    h.counter = s->c_hitch;
    s->c_hitch = marv_proto_counter_next(s->c_hitch);
    ck_assert_int_eq(marv_proto_pack_hitch(&h, &f), MARV_OK);
    return f;
}

/* Sensor frames sampled at t0 + i * 20 ms (i = 0..n-1), received `delay` us later: WHEEL_ODOM
 * then HITCH 200 us after it. */
static void schedule(script *s, uint64_t t0, int n, uint64_t delay)
{
    int i;
    for (i = 0; i < n; ++i) {
        const uint64_t ts = t0 + (uint64_t)i * 20u * MS;
        marv_can_frame o = odom_frame(s, ts), h = hitch_frame(s);
        add_frame(ts + delay, &o);
        add_frame(ts + delay + 200u, &h);
    }
}

/* The target's loop: poll, sleep until the next frame or next_us, hand over every frame that
 * arrived (drain), poll again. Polls at most max_out frames each time. */
static void run_until_max(marv_node *n, uint64_t t_end, size_t max_out)
{
    int guard = 0;
    for (;;) {
        marv_can_frame buf[16];
        uint64_t next = 0u, tf, t;
        int k, i;
        k = marv_node_poll(n, g_now, buf, max_out, &next);
        ck_assert_int_ge(k, 0);
        for (i = 0; i < k; ++i) {
            ck_assert_int_lt(g_nout, MAX_OUT);
            g_out[g_nout].t = g_now;
            g_out[g_nout].f = buf[i];
            g_nout++;
        }
        ck_assert_msg(next >= g_now, "next_us %llu before now %llu", (unsigned long long)next,
                      (unsigned long long)g_now);
        tf = g_iev < g_nev ? g_ev[g_iev].t : UINT64_MAX;
        t = tf < next ? tf : next;
        if (t > t_end) {
            g_now = t_end;
            return;
        }
        if (t > g_now) {
            g_now = t;
        }
        while (g_iev < g_nev && g_ev[g_iev].t <= g_now) {
            g_rc_last[g_iev] = marv_node_on_frame(n, &g_ev[g_iev].f, g_ev[g_iev].t);
            g_iev++;
        }
        ck_assert_int_lt(++guard, 200000);
    }
}

static void run_until(marv_node *n, uint64_t t_end) { run_until_max(n, t_end, 16u); }

/* The i-th output frame of identifier id (i from 0), or NULL. */
static const out_rec *nth_out(uint32_t id, int i)
{
    int k;
    for (k = 0; k < g_nout; ++k) {
        if (g_out[k].f.id == id && i-- == 0) {
            return &g_out[k];
        }
    }
    return NULL;
}

static int count_out(uint32_t id)
{
    int k, c = 0;
    for (k = 0; k < g_nout; ++k) {
        c += g_out[k].f.id == id;
    }
    return c;
}

static marv_msg_wheel_cmd cmd_of(const out_rec *r)
{
    marv_msg_wheel_cmd c;
    ck_assert_ptr_nonnull(r);
    ck_assert_int_eq(marv_proto_unpack_wheel_cmd(&r->f, &c), MARV_OK);
    return c;
}

static marv_msg_ctrl_status1 st1_of(const out_rec *r)
{
    marv_msg_ctrl_status1 s;
    ck_assert_ptr_nonnull(r);
    ck_assert_int_eq(marv_proto_unpack_ctrl_status1(&r->f, &s), MARV_OK);
    return s;
}

static marv_msg_heartbeat hb_of(const out_rec *r)
{
    marv_msg_heartbeat h;
    ck_assert_ptr_nonnull(r);
    ck_assert_int_eq(marv_proto_unpack_heartbeat(&r->f, &h), MARV_OK);
    return h;
}

static marv_node g_node;

/* The default node: the paper's controller, start pose on the lemniscate's crossing. */
static void node_cfg(marv_node_config *cfg)
{
    ck_assert_int_eq(marv_node_default_config(cfg), MARV_OK);
    cfg->start_tractor.x = 0.0f;
    cfg->start_tractor.y = 0.0f;
    cfg->start_tractor.psi = 0.0f;
}

static void start_node(const marv_node_config *cfg, uint64_t t0)
{
    bus_reset();
    g_now = t0;
    ck_assert_int_eq(marv_node_init(&g_node, cfg, t0), MARV_OK);
}

/* ----------------------------------------------------------------- init */
START_TEST(test_init_rejects)
{
    marv_node_config cfg;
    node_cfg(&cfg);
    ck_assert_int_eq(marv_node_init(NULL, &cfg, 0u), MARV_E_NULL);
    ck_assert_int_eq(marv_node_init(&g_node, NULL, 0u), MARV_E_NULL);
    cfg.sync_window_us = 100001u;
    ck_assert_int_eq(marv_node_init(&g_node, &cfg, 0u), MARV_NODE_E_SYNC);
    node_cfg(&cfg);
    cfg.sync_lead_us = 50001u;
    ck_assert_int_eq(marv_node_init(&g_node, &cfg, 0u), MARV_NODE_E_SYNC);
    node_cfg(&cfg);
    cfg.lock_timeout_us = 0u;
    ck_assert_int_eq(marv_node_init(&g_node, &cfg, 0u), MARV_NODE_E_TIMEOUT);
    node_cfg(&cfg);
    cfg.startup_timeout_us = 0u;
    ck_assert_int_eq(marv_node_init(&g_node, &cfg, 0u), MARV_NODE_E_TIMEOUT);
    node_cfg(&cfg);
    cfg.stop_frames = 0u;
    ck_assert_int_eq(marv_node_init(&g_node, &cfg, 0u), MARV_NODE_E_STOP_FRAMES);
    cfg.stop_frames = 9u;
    ck_assert_int_eq(marv_node_init(&g_node, &cfg, 0u), MARV_NODE_E_STOP_FRAMES);
    node_cfg(&cfg);
    cfg.ctrl.period_ms = 0u;
    ck_assert_int_eq(marv_node_init(&g_node, &cfg, 0u), MARV_NODE_E_PERIOD);
    node_cfg(&cfg);
    cfg.ctrl.speed_mps = 0.0f; /* the controller's own check */
    ck_assert_int_eq(marv_node_init(&g_node, &cfg, 0u), MARV_CTRL_E_SPEED);
    node_cfg(&cfg);
    cfg.start_tractor.x = NAN;
    ck_assert_int_eq(marv_node_init(&g_node, &cfg, 0u), MARV_CTRL_E_START);
    /* a rejected init leaves a node that refuses everything */
    {
        marv_can_frame f, out[4];
        uint64_t next;
        memset(&f, 0, sizeof(f));
        ck_assert_int_eq(marv_node_on_frame(&g_node, &f, 0u), MARV_NODE_E_NOT_INIT);
        ck_assert_int_eq(marv_node_poll(&g_node, 0u, out, 4u, &next), MARV_NODE_E_NOT_INIT);
        ck_assert_int_eq(marv_node_on_frame(NULL, &f, 0u), MARV_E_NULL);
        ck_assert_int_eq(marv_node_poll(&g_node, 0u, NULL, 4u, &next), MARV_E_NULL);
    }
    ck_assert_ptr_null(marv_node_get_status(NULL));
    ck_assert_ptr_null(marv_node_rx_stats(NULL, 0));
}
END_TEST

START_TEST(test_protocol_facts_applied)
{
    marv_node_config cfg;
    node_cfg(&cfg);
    cfg.ctrl.est.counter_bits = 32u;
    cfg.ctrl.est.max_tick_step = 0x7FFFFFu + 100u;
    start_node(&cfg, 0u);
    ck_assert_uint_eq(g_node.cfg.ctrl.est.counter_bits, 24u);
    ck_assert_uint_eq(g_node.cfg.ctrl.est.max_tick_step, 0x7FFFFFu); /* below 2^23 */
}
END_TEST

/* ----------------------------------------------------------------- heartbeats, waiting */
START_TEST(test_boot_heartbeats_and_startup_timeout)
{
    marv_node_config cfg;
    marv_msg_heartbeat h;
    node_cfg(&cfg);
    start_node(&cfg, 5000000u); /* any clock origin */
    run_until(&g_node, 5000000u + 10500000u);
    /* one BOOT heartbeat per second from init: at 0, 1, ..., 10 s */
    ck_assert_int_eq(count_out(MARV_PROTO_ID_HEARTBEAT_BASE + MARV_PROTO_NODE_CONTROLLER), 11);
    h = hb_of(nth_out(0x701u, 0));
    ck_assert_uint_eq(h.state, MARV_PROTO_STATE_BOOT);
    ck_assert_uint_eq(h.uptime_ms, 0u);
    ck_assert_uint_eq(nth_out(0x701u, 0)->t, 5000000u);
    h = hb_of(nth_out(0x701u, 3));
    ck_assert_uint_eq(h.uptime_ms, 3000u);
    ck_assert_uint_eq(h.counter, 3u);
    h = hb_of(nth_out(0x701u, 10));
    ck_assert_uint_eq(h.counter, 10u);
    ck_assert_int_eq(count_out(MARV_PROTO_ID_WHEEL_CMD), 0);
    ck_assert_int_eq(marv_node_get_status(&g_node)->startup_timeout, 1);
    ck_assert_int_eq(marv_node_get_status(&g_node)->state, MARV_NODE_WAITING);
}
END_TEST

/* The millisecond clocks over long runs: uptime in the heartbeat exact after 5 h (beyond the
 * 2^32 us of a 32-bit microsecond count) and modulo 2^32 ms after 60 days. */
START_TEST(test_uptime_long_run)
{
    marv_node_config cfg;
    marv_can_frame out[8];
    uint64_t next;
    const uint64_t t0 = 1000000000000ull; /* any origin */
    const uint64_t h = 3600000000ull;
    int k;
    node_cfg(&cfg);
    start_node(&cfg, t0);
    ck_assert_int_eq(marv_node_poll(&g_node, t0, out, 8u, &next), 1);
    ck_assert_uint_eq(hb_of(&(out_rec){t0, out[0]}).uptime_ms, 0u);
    k = marv_node_poll(&g_node, t0 + 2u * h + 777u, out, 8u, &next);
    ck_assert_int_eq(k, 1);
    ck_assert_uint_eq(hb_of(&(out_rec){0u, out[0]}).uptime_ms, 7200000u);
    k = marv_node_poll(&g_node, t0 + 5u * h + 1999u, out, 8u, &next);
    ck_assert_int_eq(k, 1);
    ck_assert_uint_eq(hb_of(&(out_rec){0u, out[0]}).uptime_ms, 18000001u);
    k = marv_node_poll(&g_node, t0 + 60u * 24u * h + 5000u, out, 8u, &next);
    ck_assert_int_eq(k, 1);
    /* 60 days = 5,184,000,000 ms; modulo 2^32 = 889,032,704; + 5 ms */
    ck_assert_uint_eq(hb_of(&(out_rec){0u, out[0]}).uptime_ms, 889032709u);
}
END_TEST

/* ----------------------------------------------------------------- the synchronised schedule */
START_TEST(test_lock_and_sync_schedule)
{
    marv_node_config cfg;
    script s;
    const marv_node_status *st;
    node_cfg(&cfg);
    start_node(&cfg, 0u);
    script_init(&s, 0.0);
    /* samples at 5, 25, 45 ... ms, received 1 ms later (odometry), hitch 0.2 ms after that */
    schedule(&s, 5u * MS, 60, 1u * MS);
    run_until(&g_node, 1100u * MS);
    /* pair 1 complete at 6.2 ms -> LOCKING; pair 2 complete at 26.2 ms -> epoch, step 0 */
    st = marv_node_get_status(&g_node);
    ck_assert_uint_eq(st->epoch_us, 26200u);
    ck_assert_uint_eq(nth_out(MARV_PROTO_ID_WHEEL_CMD, 0)->t, 26200u);
    /* step 1: deadline 126.2 ms, window opens at 116.2: the pair received at 126.0/126.2 */
    ck_assert_uint_eq(nth_out(MARV_PROTO_ID_WHEEL_CMD, 1)->t, 126200u);
    /* every later step on the same phase */
    ck_assert_uint_eq(nth_out(MARV_PROTO_ID_WHEEL_CMD, 9)->t, 926200u);
    ck_assert_uint_eq(st->steps, 11u); /* 0..10 by 1100 ms */
    ck_assert_uint_eq(st->sync_timeouts, 0u);
    ck_assert_uint_eq(st->skipped_periods, 0u);
    /* each step: WHEEL_CMD, then CTRL_STATUS1 and 2 at the same instant */
    ck_assert_uint_eq(nth_out(MARV_PROTO_ID_CTRL_STATUS1, 1)->t, 126200u);
    ck_assert_uint_eq(nth_out(MARV_PROTO_ID_CTRL_STATUS2, 1)->t, 126200u);
    /* alive counters run mod 16, and every frame has a valid CRC (unpack checks it) */
    ck_assert_uint_eq(cmd_of(nth_out(MARV_PROTO_ID_WHEEL_CMD, 0)).counter, 0u);
    ck_assert_uint_eq(cmd_of(nth_out(MARV_PROTO_ID_WHEEL_CMD, 10)).counter, 10u);
    ck_assert_uint_eq(st1_of(nth_out(MARV_PROTO_ID_CTRL_STATUS1, 3)).counter, 3u);
    ck_assert_uint_eq(st1_of(nth_out(MARV_PROTO_ID_CTRL_STATUS1, 3)).mode, MARV_MODE_FOLLOWING);
    ck_assert_uint_eq(cmd_of(nth_out(MARV_PROTO_ID_WHEEL_CMD, 3)).enable, 1u);
    /* heartbeat OPERATIONAL once running (the one at 1 s) */
    ck_assert_uint_eq(hb_of(nth_out(0x701u, 1)).state, MARV_PROTO_STATE_OPERATIONAL);
    ck_assert_uint_eq(marv_node_rx_stats(&g_node, 0)->accepted, 55u); /* 5..1085 ms */
    ck_assert_uint_eq(marv_node_rx_stats(&g_node, 1)->bad_crc, 0u);
}
END_TEST

/* Sensors whose frames come 2 ms after (deadline - lead) and 8 ms before: both on one side of
 * the window's opening; the step waits only for the pair inside the window. */
START_TEST(test_window_lead)
{
    marv_node_config cfg;
    script s;
    node_cfg(&cfg);
    start_node(&cfg, 0u);
    script_init(&s, 0.0);
    /* samples every 20 ms from 0; after the lock the epoch is 20.2 ms; later deadlines are
     * 120.2, 220.2, ...; the window opens at 110.2: the pair at 100/100.2 is before it, the one
     * at 120/120.2 inside: step 1 at 120.2 ms */
    schedule(&s, 0u, 20, 0u);
    run_until(&g_node, 300u * MS);
    ck_assert_uint_eq(marv_node_get_status(&g_node)->epoch_us, 20200u);
    ck_assert_uint_eq(nth_out(MARV_PROTO_ID_WHEEL_CMD, 1)->t, 120200u);
    ck_assert_uint_eq(nth_out(MARV_PROTO_ID_WHEEL_CMD, 2)->t, 220200u);
}
END_TEST

/* A start on a burst: the first two sensor pairs were queued (a serial line the node did not
 * read yet) and arrive together at 1030.5 ms, so the clock starts on that instant, 10.5 ms
 * after the sensors' grid (1000 + 20 j ms). The window of step k then opens at 1120.5 + 100 k:
 * right at the grid, where the pairs come with +-3 ms of jitter; a fixed schedule would take
 * the pair at the grid point one step and the one 20 ms later the next (periods of 80 and
 * 120 ms). Following the phase, the deadlines move onto the pairs and the steps keep 100 ms
 * within the jitter. */
START_TEST(test_follows_sensor_phase)
{
    marv_node_config cfg;
    script s;
    const marv_node_status *st;
    int i, k, bad = 0;
    node_cfg(&cfg);
    start_node(&cfg, 0u);
    script_init(&s, 0.0);
    lcg_seed(7u);
    for (i = 0; i < 200; ++i) {
        const uint64_t ts = 1000000u + (uint64_t)i * 20000u;
        const uint64_t jitter = (uint64_t)(lcg_range(0.0, 6000.0)); /* 0..6 ms, mean 3 */
        marv_can_frame o = odom_frame(&s, ts), h = hitch_frame(&s);
        if (i < 2) { /* the burst: odometry, hitch, odometry, hitch, 50 us apart */
            add_frame(1030500u + (uint64_t)i * 100u, &o);
            add_frame(1030550u + (uint64_t)i * 100u, &h);
        } else {
            add_frame(ts + jitter, &o);
            add_frame(ts + jitter + 200u, &h);
        }
    }
    run_until(&g_node, 4900000u);
    st = marv_node_get_status(&g_node);
    ck_assert_uint_eq(st->epoch_us, 1030650u);
    for (k = 10; k + 1 < count_out(MARV_PROTO_ID_WHEEL_CMD); ++k) {
        const uint64_t a = nth_out(MARV_PROTO_ID_WHEEL_CMD, k)->t;
        const uint64_t b = nth_out(MARV_PROTO_ID_WHEEL_CMD, k + 1)->t;
        bad += (b - a > 107000u || b - a < 93000u);
    }
    ck_assert_msg(bad == 0, "%d step periods off 100 +- 7 ms", bad);
    ck_assert_uint_eq(st->sync_timeouts, 0u);
    /* the deadlines moved by about the 10.5 ms of the burst, minus the 3 ms mean jitter */
    ck_assert_int_lt(st->phase_us, -4000);
    ck_assert_int_gt(st->phase_us, -11000);
}
END_TEST

START_TEST(test_free_running)
{
    marv_node_config cfg;
    script s;
    node_cfg(&cfg);
    cfg.sync_window_us = 0u;
    start_node(&cfg, 0u);
    script_init(&s, 0.0);
    schedule(&s, 3u * MS, 30, 0u);
    run_until(&g_node, 450u * MS);
    /* no lock: the clock starts at the first pair (3.2 ms), steps at exactly 100 ms after */
    ck_assert_uint_eq(nth_out(MARV_PROTO_ID_WHEEL_CMD, 0)->t, 3200u);
    ck_assert_uint_eq(nth_out(MARV_PROTO_ID_WHEEL_CMD, 1)->t, 103200u);
    ck_assert_uint_eq(nth_out(MARV_PROTO_ID_WHEEL_CMD, 4)->t, 403200u);
}
END_TEST

/* A sensor stall: the step runs at the window's end (deadline + 25 ms) with what there is;
 * after 3 periods without data the supervisor's stale rule stops the vehicle (FAULT). */
START_TEST(test_stall_then_stale_fault)
{
    marv_node_config cfg;
    script s;
    marv_msg_ctrl_status1 s1;
    const marv_node_status *st;
    int i, fault_step = -1;
    node_cfg(&cfg);
    start_node(&cfg, 0u);
    script_init(&s, 0.0);
    schedule(&s, 0u, 11, 0u); /* 0..200 ms, then silence */
    run_until(&g_node, 1000u * MS);
    st = marv_node_get_status(&g_node);
    /* epoch 20.2; step 1 at 120.2 (pair at 120); step 2 due at 220.2: last pair at 200 is
     * before the window (210.2) -> runs at 245.2 ms; then 345.2, 445.2, ... */
    ck_assert_uint_eq(nth_out(MARV_PROTO_ID_WHEEL_CMD, 1)->t, 120200u);
    ck_assert_uint_eq(nth_out(MARV_PROTO_ID_WHEEL_CMD, 2)->t, 245200u);
    ck_assert_uint_eq(nth_out(MARV_PROTO_ID_WHEEL_CMD, 3)->t, 345200u);
    ck_assert_uint_ge(st->sync_timeouts, 7u);
    for (i = 0; i < count_out(MARV_PROTO_ID_CTRL_STATUS1); ++i) {
        s1 = st1_of(nth_out(MARV_PROTO_ID_CTRL_STATUS1, i));
        if (s1.mode == MARV_MODE_FAULT && fault_step < 0) {
            fault_step = i;
            ck_assert_uint_ne(s1.faults & (MARV_FAULT_STALE_WHEEL | MARV_FAULT_STALE_HITCH), 0u);
        }
    }
    /* the newest sample is from 200 ms (controller clock 179.8 ms); 3 periods = 300 ms later
     * is 479.8: the step at 545.2 ms (controller 525) is the first one past it */
    ck_assert_int_eq(fault_step, 5);
    ck_assert_uint_eq(nth_out(MARV_PROTO_ID_CTRL_STATUS1, 5)->t, 545200u);
    ck_assert_uint_eq(cmd_of(nth_out(MARV_PROTO_ID_WHEEL_CMD, 5)).enable, 0u);
    ck_assert_int_eq(cmd_of(nth_out(MARV_PROTO_ID_WHEEL_CMD, 5)).left_mm_s, 0);
    ck_assert_uint_eq(hb_of(nth_out(0x701u, 1)).state, MARV_PROTO_STATE_FAULT); /* at 1 s */
}
END_TEST

/* A burst: four sensor samples held back and delivered at one instant. On the counters' grid
 * the measured speed stays the true 0.3 m/s; stamped with the receive times it does not (the
 * diagnostic mode shows why the stampers exist). */
static double speed_after_burst(int rx_stamps)
{
    marv_node_config cfg;
    script s;
    int i;
    node_cfg(&cfg);
    cfg.rx_sample_times = (uint8_t)rx_stamps;
    start_node(&cfg, 0u);
    script_init(&s, 0.3);
    for (i = 0; i < 40; ++i) {
        const uint64_t ts = (uint64_t)i * 20u * MS;
        /* samples 240..300 ms wait in a buffer until 315 ms */
        const uint64_t rx = (ts >= 240u * MS && ts <= 300u * MS) ? 315u * MS : ts;
        marv_can_frame o = odom_frame(&s, ts), h = hitch_frame(&s);
        add_frame(rx, &o);
        add_frame(rx + 200u, &h);
    }
    /* epoch 20.2 ms; step 2 at 220.2 takes the samples of 220 ms (stamped 199 ms on the
     * controller's clock); step 3 (deadline 320.2, window from 310.2) runs at 315.2 when the
     * burst completes a fresh pair, with the newest sample of 300 ms: on the counters' grid
     * 279 ms, 80 ms after the previous one as it really was; by its receive time 294 ms */
    run_until(&g_node, 316u * MS);
    ck_assert_uint_eq(marv_node_get_status(&g_node)->steps, 4u);
    ck_assert_uint_eq(marv_node_get_status(&g_node)->last_step_us, 315200u);
    return (double)marv_node_last_outputs(&g_node)->est.u0;
}

START_TEST(test_burst_sample_times)
{
    const double v_counter = speed_after_burst(0);
    const double v_rx = speed_after_burst(1);
    /* on the grid: 80 ms between the samples, plus the stamper's slow pull of +1 ms on the
     * two burst frames that came within 2 periods of their place: 0.3 * 80 / 82 = 0.2927 */
    ck_assert_msg(fabs(v_counter - 0.3 * 80.0 / 82.0) < 0.001, "counter stamps: u0 %.4f",
                  v_counter);
    /* by receive time: 95 ms (294 - 199): 0.3 * 80 / 95 = 0.2526 */
    ck_assert_msg(fabs(v_rx - 0.3 * 80.0 / 95.0) < 0.001, "rx stamps: u0 %.4f", v_rx);
}
END_TEST

/* Rejected frames: a replayed (old counter) and a repeated odometry frame, a bad CRC, a wrong
 * length: each rejected with its reason, counted, and without effect on the command. */
START_TEST(test_bad_frames_rejected_and_counted)
{
    marv_node_config cfg;
    script s;
    marv_can_frame bad, replay, len7;
    const marv_proto_rx_stats *os, *hs;
    marv_msg_wheel_cmd c_ref, c_bad;
    int i;

    /* reference run without the bad frames */
    node_cfg(&cfg);
    start_node(&cfg, 0u);
    script_init(&s, 0.2);
    schedule(&s, 0u, 30, 0u);
    run_until(&g_node, 555u * MS);
    c_ref = cmd_of(nth_out(MARV_PROTO_ID_WHEEL_CMD, 5));

    start_node(&cfg, 0u);
    script_init(&s, 0.2);
    schedule(&s, 0u, 30, 0u);
    /* the frames of sample 10 (200 ms) sent again at 330 ms: a replay (stale counter) */
    replay = g_ev[20].f;
    ck_assert_uint_eq(replay.id, MARV_PROTO_ID_WHEEL_ODOM);
    add_frame(330u * MS, &replay);
    /* the odometry frame of 340 ms sent twice: repeated */
    for (i = 0; i < g_nev; ++i) {
        if (g_ev[i].t == 340u * MS && g_ev[i].f.id == MARV_PROTO_ID_WHEEL_ODOM) {
            marv_can_frame dup = g_ev[i].f;
            add_frame(341u * MS, &dup);
            break;
        }
    }
    /* a frame with a flipped data bit (CRC) claiming huge ticks, and a 7-byte frame */
    bad = g_ev[30].f;
    bad.data[0] ^= 0x40u;
    add_frame(350u * MS, &bad);
    len7 = g_ev[31].f;
    len7.len = 7u;
    add_frame(351u * MS, &len7);
    run_until(&g_node, 555u * MS);
    os = marv_node_rx_stats(&g_node, 0);
    hs = marv_node_rx_stats(&g_node, 1);
    ck_assert_uint_eq(os->stale, 1u);
    ck_assert_uint_eq(os->repeated, 1u);
    ck_assert_uint_eq(os->bad_crc, 1u);
    ck_assert_uint_eq(hs->bad_len, 1u);
    ck_assert_uint_eq(os->accepted, 28u); /* 0..540 ms */
    for (i = 0; i < g_nev; ++i) {
        if (g_ev[i].t == 330u * MS) {
            ck_assert_int_eq(g_rc_last[i], MARV_PROTO_E_STALE);
        } else if (g_ev[i].t == 341u * MS) {
            ck_assert_int_eq(g_rc_last[i], MARV_PROTO_E_REPEATED);
        } else if (g_ev[i].t == 350u * MS) {
            ck_assert_int_eq(g_rc_last[i], MARV_PROTO_E_CRC);
        } else if (g_ev[i].t == 351u * MS) {
            ck_assert_int_eq(g_rc_last[i], MARV_PROTO_E_LEN);
        }
    }
    /* the command of step 5 is the same as without the bad frames */
    c_bad = cmd_of(nth_out(MARV_PROTO_ID_WHEEL_CMD, 5));
    ck_assert_int_eq(c_bad.left_mm_s, c_ref.left_mm_s);
    ck_assert_int_eq(c_bad.right_mm_s, c_ref.right_mm_s);
    ck_assert_uint_eq(marv_node_get_status(&g_node)->stop_latched, 0u);
}
END_TEST

START_TEST(test_other_ids_ignored)
{
    marv_node_config cfg;
    marv_can_frame f;
    node_cfg(&cfg);
    start_node(&cfg, 0u);
    memset(&f, 0, sizeof(f));
    f.id = MARV_PROTO_ID_WHEEL_CMD; /* our own command echoed, another node's status */
    f.len = 8u;
    ck_assert_int_eq(marv_node_on_frame(&g_node, &f, 10u), MARV_NODE_IGNORED);
    f.id = 0x702u;
    ck_assert_int_eq(marv_node_on_frame(&g_node, &f, 11u), MARV_NODE_IGNORED);
    ck_assert_uint_eq(marv_node_get_status(&g_node)->ignored, 2u);
}
END_TEST

/* STOP (`cansend vcan0 010#01`): latched; the next step ends the mission (zero command). */
START_TEST(test_stop_frame_latches)
{
    marv_node_config cfg;
    script s;
    marv_can_frame stop;
    marv_msg_stop m;
    int i, stop_seen = 0;
    node_cfg(&cfg);
    start_node(&cfg, 0u);
    script_init(&s, 0.0);
    schedule(&s, 0u, 50, 0u);
    m.request = 0u; /* a zero request is no stop */
    ck_assert_int_eq(marv_proto_pack_stop(&m, &stop), MARV_OK);
    add_frame(150u * MS, &stop);
    m.request = 1u;
    ck_assert_int_eq(marv_proto_pack_stop(&m, &stop), MARV_OK);
    ck_assert_uint_eq(stop.len, 1u);
    ck_assert_uint_eq(stop.data[0], 1u);
    add_frame(250u * MS, &stop);
    run_until(&g_node, 800u * MS);
    ck_assert_uint_eq(marv_node_get_status(&g_node)->stop_latched, 1u);
    ck_assert_uint_eq(marv_node_get_status(&g_node)->stop_source, 1u);
    /* steps 0..2 (20.2, 120.2, 220.2) follow; step 3 (320.2) after the STOP at 250 does not */
    ck_assert_uint_eq(st1_of(nth_out(MARV_PROTO_ID_CTRL_STATUS1, 2)).mode, MARV_MODE_FOLLOWING);
    for (i = 3; i < count_out(MARV_PROTO_ID_CTRL_STATUS1); ++i) {
        const marv_msg_ctrl_status1 s1 = st1_of(nth_out(MARV_PROTO_ID_CTRL_STATUS1, i));
        const marv_msg_wheel_cmd c = cmd_of(nth_out(MARV_PROTO_ID_WHEEL_CMD, i));
        ck_assert_msg(s1.mode == MARV_MODE_STOPPING || s1.mode == MARV_MODE_DONE, "mode %u",
                      (unsigned)s1.mode);
        ck_assert_int_eq(c.left_mm_s, 0);
        ck_assert_int_eq(c.right_mm_s, 0);
        stop_seen++;
    }
    ck_assert_int_ge(stop_seen, 4);
}
END_TEST

/* The drive reports its latched emergency stop in WHEEL_ODOM: the node latches too. */
START_TEST(test_drive_estop_latches)
{
    marv_node_config cfg;
    script s;
    node_cfg(&cfg);
    start_node(&cfg, 0u);
    script_init(&s, 0.0);
    schedule(&s, 0u, 10, 0u);
    s.estop = 1u;
    schedule(&s, 200u * MS, 10, 0u);
    run_until(&g_node, 600u * MS);
    ck_assert_uint_eq(marv_node_get_status(&g_node)->stop_latched, 1u);
    ck_assert_uint_eq(marv_node_get_status(&g_node)->stop_source, 2u);
    ck_assert_uint_ne(st1_of(nth_out(MARV_PROTO_ID_CTRL_STATUS1, 4)).mode, MARV_MODE_FOLLOWING);
}
END_TEST

/* A hitch encoder that reports "invalid": no reading; stale after 3 periods; FAULT. */
START_TEST(test_hitch_invalid_goes_stale)
{
    marv_node_config cfg;
    script s;
    int i, fault = -1;
    node_cfg(&cfg);
    start_node(&cfg, 0u);
    script_init(&s, 0.0);
    schedule(&s, 0u, 10, 0u);  /* 0..180 ms valid */
    s.hitch_valid = 0x1u;      /* hitch 2 invalid from 200 ms on */
    schedule(&s, 200u * MS, 30, 0u);
    run_until(&g_node, 900u * MS);
    ck_assert_uint_eq(marv_node_get_status(&g_node)->hitch_invalid, 30u);
    ck_assert_uint_eq(marv_node_rx_stats(&g_node, 1)->accepted, 40u); /* the checker passed them */
    for (i = 0; i < count_out(MARV_PROTO_ID_CTRL_STATUS1); ++i) {
        const marv_msg_ctrl_status1 s1 = st1_of(nth_out(MARV_PROTO_ID_CTRL_STATUS1, i));
        if (s1.mode == MARV_MODE_FAULT) {
            ck_assert_uint_ne(s1.faults & MARV_FAULT_STALE_HITCH, 0u);
            ck_assert_uint_eq(s1.faults & MARV_FAULT_STALE_WHEEL, 0u);
            fault = i;
            break;
        }
    }
    /* the last valid hitch sample (180 ms) is stamped 160 ms on the controller's clock; from
     * step 2 on the steps wait for the window's end (no fresh hitch): 245.2, 345.2, 445.2,
     * 545.2 ms, i.e. 225, 325, 425, 525 ms on its clock; older than 3 periods (300 ms) first
     * at 525: step 5 */
    ck_assert_int_eq(fault, 5);
}
END_TEST

/* 24-bit tick counters wrap on the bus; the node unwraps them (no estimator fault, the speed
 * measured through the wrap is the true one). */
/* A drive that reports its command timeout before the start was left by a controller that
 * died mid-run: the node locks on the sensors and starts its clock, but the controller is in
 * FAULT (INTERRUPTED) from the first step: every command disabled and zero, every status
 * FAULT, the heartbeat FAULT. With ack_interrupted (an operator checked the vehicle) it
 * follows. */
START_TEST(test_interrupted_run_is_not_resumed)
{
    marv_node_config cfg;
    script s;
    int i, n;
    node_cfg(&cfg);
    start_node(&cfg, 0u);
    script_init(&s, 0.0);
    s.cmd_timeout = 1u;
    schedule(&s, 0u, 40, 0u);
    run_until(&g_node, 790u * MS);
    ck_assert_int_eq(marv_node_get_status(&g_node)->state, MARV_NODE_RUNNING);
    ck_assert_uint_eq(marv_node_get_status(&g_node)->drive_timeout_before_start, 1u);
    ck_assert_uint_eq(marv_node_get_status(&g_node)->start_refused, 1u);
    n = count_out(MARV_PROTO_ID_WHEEL_CMD);
    ck_assert_int_eq(n, 8); /* steps at 20.2, 120.2, ..., 720.2 ms */
    for (i = 0; i < n; ++i) {
        const marv_msg_wheel_cmd c = cmd_of(nth_out(MARV_PROTO_ID_WHEEL_CMD, i));
        const marv_msg_ctrl_status1 s1 = st1_of(nth_out(MARV_PROTO_ID_CTRL_STATUS1, i));
        ck_assert_uint_eq(c.enable, 0u);
        ck_assert_int_eq(c.left_mm_s, 0);
        ck_assert_int_eq(c.right_mm_s, 0);
        ck_assert_uint_eq(s1.mode, MARV_MODE_FAULT);
        ck_assert_uint_eq(s1.faults, MARV_FAULT_INTERRUPTED);
    }
    /* the heartbeat after the start (at 1 s) says FAULT */
    run_until(&g_node, 1010u * MS);
    ck_assert_uint_eq(hb_of(nth_out(0x701u, 1)).state, MARV_PROTO_STATE_FAULT);
    /* the drive's timeouts are counted, no DRIVE_TIMEOUT on top: nothing was commanded */
    ck_assert_uint_eq(marv_node_get_status(&g_node)->drive_timeout_latched, 0u);

    node_cfg(&cfg);
    cfg.ack_interrupted = 1u;
    start_node(&cfg, 0u);
    script_init(&s, 0.0);
    s.cmd_timeout = 1u;
    schedule(&s, 0u, 40, 0u);
    run_until(&g_node, 300u * MS);
    ck_assert_uint_eq(marv_node_get_status(&g_node)->start_refused, 0u);
    ck_assert_uint_eq(st1_of(nth_out(MARV_PROTO_ID_CTRL_STATUS1, 0)).mode, MARV_MODE_FOLLOWING);
    ck_assert_uint_eq(cmd_of(nth_out(MARV_PROTO_ID_WHEEL_CMD, 0)).enable, 1u);
}
END_TEST

/* The hold-off: a controller that died at 0 leaves a drive that times out at 300 ms. A
 * restart that could lock at 20 ms would start before the drive says so; with
 * start_holdoff_us = 400 ms the node starts locking with the first frame after 400 ms (the
 * odometry at 400 ms), takes the hitch of 400.2 ms and the odometry of 420 ms as the fresh
 * pair (epoch 420 ms), and has seen the timeout by then. */
START_TEST(test_start_holdoff_sees_the_drive_time_out)
{
    marv_node_config cfg;
    script s;
    node_cfg(&cfg);
    cfg.start_holdoff_us = 400000u;
    start_node(&cfg, 0u);
    script_init(&s, 0.0);
    schedule(&s, 0u, 15, 0u);  /* 0..280 ms: still following the dead controller's commands */
    s.cmd_timeout = 1u;
    schedule(&s, 300u * MS, 20, 0u);
    run_until(&g_node, 600u * MS);
    ck_assert_int_eq(marv_node_get_status(&g_node)->state, MARV_NODE_RUNNING);
    ck_assert_uint_eq(marv_node_get_status(&g_node)->epoch_us, 420000u);
    ck_assert_uint_eq(marv_node_get_status(&g_node)->start_refused, 1u);
    ck_assert_uint_eq(st1_of(nth_out(MARV_PROTO_ID_CTRL_STATUS1, 0)).faults,
                      MARV_FAULT_INTERRUPTED);
    /* without it, the same frames start a mission at 20.2 ms */
    node_cfg(&cfg);
    start_node(&cfg, 0u);
    script_init(&s, 0.0);
    schedule(&s, 0u, 15, 0u);
    run_until(&g_node, 250u * MS);
    ck_assert_uint_eq(marv_node_get_status(&g_node)->epoch_us, 20200u);
    ck_assert_uint_eq(marv_node_get_status(&g_node)->start_refused, 0u);
    /* the hold-off is bounded */
    node_cfg(&cfg);
    cfg.start_holdoff_us = 10000001u;
    ck_assert_int_eq(marv_node_init(&g_node, &cfg, 0u), MARV_NODE_E_HOLDOFF);
}
END_TEST

/* While running: the drive reports its command timeout in the frames of 400..480 ms (100 ms:
 * a short stop, ridden through and counted), then in those from 1000 ms on; the latest frame
 * 160 ms after the first (1160 ms) is past MARV_NODE_DRIVE_TIMEOUT_US (150 ms): the step after
 * it (1220.2 ms) latches DRIVE_TIMEOUT. */
START_TEST(test_drive_timeout_while_running_latches)
{
    marv_node_config cfg;
    script s;
    int i, first = -1;
    node_cfg(&cfg);
    start_node(&cfg, 0u);
    script_init(&s, 0.0);
    schedule(&s, 0u, 20, 0u);        /* 0..380 */
    s.cmd_timeout = 1u;
    schedule(&s, 400u * MS, 5, 0u);  /* 400..480 */
    s.cmd_timeout = 0u;
    schedule(&s, 500u * MS, 25, 0u); /* 500..980 */
    s.cmd_timeout = 1u;
    schedule(&s, 1000u * MS, 25, 0u);
    run_until(&g_node, 1480u * MS);
    for (i = 0; i < count_out(MARV_PROTO_ID_CTRL_STATUS1); ++i) {
        const marv_msg_ctrl_status1 s1 = st1_of(nth_out(MARV_PROTO_ID_CTRL_STATUS1, i));
        if (s1.mode == MARV_MODE_FAULT) {
            ck_assert_uint_eq(s1.faults, MARV_FAULT_DRIVE_TIMEOUT);
            first = i;
            break;
        }
    }
    ck_assert_int_eq(first, 12); /* the step at 1220.2 ms */
    ck_assert_uint_eq(nth_out(MARV_PROTO_ID_CTRL_STATUS1, first)->t, 1220200u);
    ck_assert_uint_eq(cmd_of(nth_out(MARV_PROTO_ID_WHEEL_CMD, first)).enable, 0u);
    ck_assert_uint_eq(cmd_of(nth_out(MARV_PROTO_ID_WHEEL_CMD, first - 1)).enable, 1u);
    ck_assert_uint_eq(marv_node_get_status(&g_node)->drive_timeout_latched, 1u);
    ck_assert_uint_eq(marv_node_get_status(&g_node)->drive_timeouts, 5u + 25u);
}
END_TEST

START_TEST(test_tick_wrap)
{
    marv_node_config cfg;
    script s;
    node_cfg(&cfg);
    start_node(&cfg, 0u);
    script_init(&s, 0.3);
    s.base_ticks = 0xFFFFFFu - 20000u; /* wraps after ~0.16 m, i.e. ~0.5 s */
    schedule(&s, 0u, 60, 0u);
    run_until(&g_node, 1150u * MS);
    ck_assert_uint_eq(st1_of(nth_out(MARV_PROTO_ID_CTRL_STATUS1, 10)).faults, 0u);
    ck_assert_double_eq_tol((double)marv_node_last_outputs(&g_node)->est.u0, 0.3, 0.003);
}
END_TEST

/* max_steps: after the last step the end frames: 3 disabled zero commands and STOPPED. */
START_TEST(test_end_after_max_steps)
{
    marv_node_config cfg;
    script s;
    int i, n_cmd;
    node_cfg(&cfg);
    cfg.max_steps = 4u;
    start_node(&cfg, 0u);
    script_init(&s, 0.0);
    schedule(&s, 0u, 40, 0u);
    run_until(&g_node, 2500u * MS);
    n_cmd = count_out(MARV_PROTO_ID_WHEEL_CMD);
    ck_assert_int_eq(n_cmd, 4 + 3);
    for (i = 4; i < 7; ++i) {
        const marv_msg_wheel_cmd c = cmd_of(nth_out(MARV_PROTO_ID_WHEEL_CMD, i));
        ck_assert_uint_eq(c.enable, 0u);
        ck_assert_int_eq(c.left_mm_s, 0);
        ck_assert_uint_eq(nth_out(MARV_PROTO_ID_WHEEL_CMD, i)->t, 320200u);
    }
    ck_assert_int_eq(marv_node_finished(&g_node), 1);
    ck_assert_int_eq(marv_node_get_status(&g_node)->state, MARV_NODE_ENDED);
    /* the STOPPED heartbeat at the end, then one per second */
    {
        int k, stopped = 0;
        for (k = 0; k < count_out(0x701u); ++k) {
            stopped += hb_of(nth_out(0x701u, k)).state == MARV_PROTO_STATE_STOPPED;
        }
        ck_assert_int_eq(stopped, 3); /* 0.32, 1.32, 2.32 s */
    }
}
END_TEST

START_TEST(test_shutdown)
{
    marv_node_config cfg;
    script s;
    marv_can_frame out[16];
    uint64_t next;
    int k, i;
    node_cfg(&cfg);
    start_node(&cfg, 0u);
    script_init(&s, 0.0);
    schedule(&s, 0u, 40, 0u);
    run_until(&g_node, 250u * MS);
    ck_assert_int_eq(marv_node_finished(&g_node), 0);
    marv_node_shutdown(&g_node);
    k = marv_node_poll(&g_node, 250u * MS, out, 16u, &next);
    ck_assert_int_eq(k, 4); /* 3 commands + heartbeat */
    for (i = 0; i < 3; ++i) {
        marv_msg_wheel_cmd c;
        ck_assert_int_eq(marv_proto_unpack_wheel_cmd(&out[i], &c), MARV_OK);
        ck_assert_uint_eq(c.enable, 0u);
    }
    ck_assert_uint_eq(out[3].id, 0x701u);
    ck_assert_int_eq(marv_node_finished(&g_node), 1);
    ck_assert_uint_eq(next, 1250u * MS);
}
END_TEST

/* A target that could not poll for 350 ms: the missed periods are skipped, not run. */
START_TEST(test_overrun_skips)
{
    marv_node_config cfg;
    script s;
    const marv_node_status *st;
    uint32_t steps_before;
    node_cfg(&cfg);
    start_node(&cfg, 0u);
    script_init(&s, 0.0);
    schedule(&s, 0u, 60, 0u);
    run_until(&g_node, 130u * MS); /* steps 0 (20.2) and 1 (120.2) */
    st = marv_node_get_status(&g_node);
    steps_before = st->steps;
    ck_assert_uint_eq(steps_before, 2u);
    /* the target stalls until 480 ms, then takes the queued frames and polls */
    g_now = 480u * MS;
    while (g_iev < g_nev && g_ev[g_iev].t <= g_now) {
        (void)marv_node_on_frame(&g_node, &g_ev[g_iev].f, g_ev[g_iev].t);
        g_iev++;
    }
    run_until(&g_node, 700u * MS);
    /* step 2's deadline 220.2 is more than a period behind at 480: k jumps to 4 (420.2),
     * periods 2 and 3 skipped; step 4 runs at 480 on the newest samples; then 520.2, 620.2 */
    ck_assert_uint_eq(st->skipped_periods, 2u);
    ck_assert_uint_eq(nth_out(MARV_PROTO_ID_WHEEL_CMD, 2)->t, 480u * MS);
    ck_assert_uint_eq(nth_out(MARV_PROTO_ID_WHEEL_CMD, 3)->t, 520200u);
    ck_assert_uint_eq(nth_out(MARV_PROTO_ID_WHEEL_CMD, 4)->t, 620200u);
}
END_TEST

/* A target that takes one frame per poll gets them all, in order, asked back at once. */
START_TEST(test_outbox_one_at_a_time)
{
    marv_node_config cfg;
    script s;
    node_cfg(&cfg);
    start_node(&cfg, 0u);
    script_init(&s, 0.0);
    schedule(&s, 0u, 20, 0u);
    run_until_max(&g_node, 250u * MS, 1u);
    ck_assert_int_eq(count_out(MARV_PROTO_ID_WHEEL_CMD), 3);
    ck_assert_int_eq(count_out(MARV_PROTO_ID_CTRL_STATUS2), 3);
    ck_assert_uint_eq(nth_out(MARV_PROTO_ID_CTRL_STATUS2, 1)->t, 120200u);
    ck_assert_uint_eq(marv_node_get_status(&g_node)->outbox_dropped, 0u);
}
END_TEST

/* The node's command is the controller's: a marv_controller stepped directly with the same
 * counters, sample times (the 20-ms grid from the epoch) and step times gives the same
 * WHEEL_CMD values (mm/s rounded) and status. */
START_TEST(test_command_is_the_controllers)
{
    marv_node_config cfg;
    marv_controller c;
    marv_controller_outputs o;
    marv_controller_inputs in;
    script s;
    uint32_t z[MARV_MAX_TRAILERS + 1], t0ticks[2];
    int k;
    node_cfg(&cfg);
    cfg.start_tractor.x = 2.6f; /* near the lemniscate's right end, facing away from it */
    cfg.start_tractor.y = 0.1f;
    cfg.start_tractor.psi = 1.4f;
    start_node(&cfg, 0u);
    script_init(&s, 0.25);
    s.base_ticks = 1000u;
    schedule(&s, 0u, 60, 0u);
    run_until(&g_node, 1150u * MS);

    /* the reference: init with the counters of the pair that started the clock (20 ms) */
    memset(z, 0, sizeof(z));
    t0ticks[0] = t0ticks[1] = ticks_at(0.25, 20u * MS, 1000u);
    cfg.ctrl.est.counter_bits = 24u;
    ck_assert_int_eq(marv_controller_init(&c, &cfg.ctrl, 0u, &cfg.start_tractor, cfg.start_gamma,
                                          t0ticks, z),
                     MARV_OK);
    ck_assert_int_eq(marv_controller_start(&c), MARV_OK);
    for (k = 0; k <= 10; ++k) {
        const uint32_t step_ms = (uint32_t)(k * 100); /* steps at 20.2 + 100 k ms */
        marv_msg_wheel_cmd cmd = cmd_of(nth_out(MARV_PROTO_ID_WHEEL_CMD, k));
        memset(&in, 0, sizeof(in));
        in.have_wheel = in.have_hitch = 1;
        /* the newest samples of step k >= 1 were taken at 20 + 100 k ms; the first frames
         * after the epoch anchor the grid at their receive ms (odometry 40 ms -> 19 ms,
         * hitch 40.2 ms -> 20 ms): odometry 100 k - 1 ms, hitch 100 k ms; step 0 uses the
         * pair that started the clock, at 0 */
        in.wheel_time_ms = k == 0 ? 0u : step_ms - 1u;
        in.hitch_time_ms = step_ms;
        in.left_ticks = in.right_ticks = ticks_at(0.25, (uint64_t)(20u + 100u * (uint32_t)k) * MS,
                                                  1000u);
        (void)marv_controller_step(&c, step_ms, &in, &o);
        ck_assert_int_eq(cmd.left_mm_s, (int32_t)lrintf(o.v_left_mps * 1000.0f));
        ck_assert_int_eq(cmd.right_mm_s, (int32_t)lrintf(o.v_right_mps * 1000.0f));
        ck_assert_uint_eq(cmd.enable, (uint8_t)o.enable);
    }
}
END_TEST

/* A sync window that does not fit in the period is refused; marv_node_fit_sync() scales the
 * defaults to a short period (20 ms: window 5 ms, lead 2 ms). */
START_TEST(test_sync_must_fit_the_period)
{
    marv_node_config cfg;
    node_cfg(&cfg);
    cfg.ctrl.period_ms = 20u;
    cfg.ctrl.sup.period_ms = 20u;
    cfg.ctrl.dyn.dt = 0.02f;
    ck_assert_int_eq(marv_node_init(&g_node, &cfg, 0u), MARV_NODE_E_SYNC); /* 25 + 10 + 4 */
    ck_assert_int_eq(marv_node_fit_sync(&cfg), MARV_OK);
    ck_assert_uint_eq(cfg.sync_window_us, 5000u);
    ck_assert_uint_eq(cfg.sync_lead_us, 2000u);
    ck_assert_int_eq(marv_node_init(&g_node, &cfg, 0u), MARV_OK);
    node_cfg(&cfg);
    ck_assert_int_eq(marv_node_fit_sync(&cfg), MARV_OK); /* 100 ms: the defaults */
    ck_assert_uint_eq(cfg.sync_window_us, 25000u);
    ck_assert_uint_eq(cfg.sync_lead_us, 10000u);
    cfg.sync_window_us = 86000u; /* 86 + 10 + 4 = 100: no room */
    ck_assert_int_eq(marv_node_init(&g_node, &cfg, 0u), MARV_NODE_E_SYNC);
    cfg.sync_window_us = 85999u;
    ck_assert_int_eq(marv_node_init(&g_node, &cfg, 0u), MARV_OK);
    cfg.ctrl.period_ms = 0u;
    ck_assert_int_eq(marv_node_fit_sync(&cfg), MARV_NODE_E_PERIOD);
    ck_assert_int_eq(marv_node_fit_sync(NULL), MARV_E_NULL);
}
END_TEST

/* A 20-ms controller whose sensors stop: it keeps stepping (each step at its window's end,
 * inside its own period) and the stale rule stops the vehicle 3 periods after the last data. */
START_TEST(test_short_period_stall_goes_stale)
{
    marv_node_config cfg;
    script s;
    int i, fault = -1;
    node_cfg(&cfg);
    cfg.ctrl.period_ms = 20u;
    cfg.ctrl.sup.period_ms = 20u;
    cfg.ctrl.dyn.dt = 0.02f;
    ck_assert_int_eq(marv_node_fit_sync(&cfg), MARV_OK);
    start_node(&cfg, 0u);
    script_init(&s, 0.0);
    schedule(&s, 0u, 11, 0u); /* 0..200 ms */
    run_until(&g_node, 600u * MS);
    /* epoch 20.2; steps every 20 ms on the pairs to 200.2 (10 steps), then at each window's
     * end (d + 5 ms): 225.2, 245.2, ... 585.2: 19 more */
    ck_assert_uint_eq(marv_node_get_status(&g_node)->steps, 29u);
    ck_assert_uint_eq(marv_node_get_status(&g_node)->skipped_periods, 0u);
    for (i = 0; i < count_out(MARV_PROTO_ID_CTRL_STATUS1); ++i) {
        const marv_msg_ctrl_status1 s1 = st1_of(nth_out(MARV_PROTO_ID_CTRL_STATUS1, i));
        if (s1.mode == MARV_MODE_FAULT) {
            ck_assert_uint_ne(s1.faults & (MARV_FAULT_STALE_WHEEL | MARV_FAULT_STALE_HITCH), 0u);
            fault = i;
            break;
        }
    }
    /* newest odometry sample stamped 179 ms (controller clock); older than 60 ms first at the
     * step at 265.2 ms (controller 245): step 12 */
    ck_assert_int_eq(fault, 12);
}
END_TEST

/* The lock: when the second pair does not come within lock_timeout_us, the clock starts anyway
 * (and the supervisor judges the sensors). */
START_TEST(test_lock_timeout_starts)
{
    marv_node_config cfg;
    script s;
    node_cfg(&cfg);
    start_node(&cfg, 0u);
    script_init(&s, 0.0);
    schedule(&s, 50u * MS, 1, 0u); /* one pair at 50 / 50.2 ms, then nothing */
    run_until(&g_node, 400u * MS);
    ck_assert_uint_eq(marv_node_get_status(&g_node)->epoch_us, 250200u); /* 50.2 + 200 */
    ck_assert_uint_eq(nth_out(MARV_PROTO_ID_WHEEL_CMD, 0)->t, 250200u);
}
END_TEST

/* Shutdown before any sensor frame: the end frames at once. */
START_TEST(test_shutdown_while_waiting)
{
    marv_node_config cfg;
    marv_can_frame out[16];
    uint64_t next;
    int k;
    node_cfg(&cfg);
    start_node(&cfg, 0u);
    ck_assert_int_eq(marv_node_poll(&g_node, 0u, out, 16u, &next), 1); /* BOOT heartbeat */
    marv_node_shutdown(&g_node);
    k = marv_node_poll(&g_node, 5000u, out, 16u, &next);
    ck_assert_int_eq(k, 4);
    ck_assert_uint_eq(out[0].id, MARV_PROTO_ID_WHEEL_CMD);
    ck_assert_uint_eq(out[3].id, 0x701u);
    ck_assert_uint_eq(hb_of(&(out_rec){0u, out[3]}).state, MARV_PROTO_STATE_STOPPED);
    ck_assert_int_eq(marv_node_finished(&g_node), 1);
    ck_assert_uint_eq(marv_node_get_status(&g_node)->steps, 0u);
}
END_TEST

/* A STOP before the start: latched; the first step already ends the mission. */
START_TEST(test_stop_before_start)
{
    marv_node_config cfg;
    script s;
    marv_can_frame stop;
    marv_msg_stop m;
    node_cfg(&cfg);
    start_node(&cfg, 0u);
    script_init(&s, 0.0);
    m.request = 1u;
    ck_assert_int_eq(marv_proto_pack_stop(&m, &stop), MARV_OK);
    add_frame(1u * MS, &stop);
    schedule(&s, 10u * MS, 20, 0u);
    run_until(&g_node, 300u * MS);
    ck_assert_uint_eq(marv_node_get_status(&g_node)->stop_latched, 1u);
    ck_assert_uint_ne(st1_of(nth_out(MARV_PROTO_ID_CTRL_STATUS1, 0)).mode, MARV_MODE_FOLLOWING);
    ck_assert_int_eq(cmd_of(nth_out(MARV_PROTO_ID_WHEEL_CMD, 0)).left_mm_s, 0);
}
END_TEST

/* Receive times before init, and going backwards: clamped (the receive clock never runs
 * backwards), the frames still count. */
START_TEST(test_receive_times_clamped)
{
    marv_node_config cfg;
    script s;
    marv_can_frame o, h;
    node_cfg(&cfg);
    start_node(&cfg, 1000000u);
    script_init(&s, 0.0);
    o = odom_frame(&s, 0u);
    h = hitch_frame(&s);
    ck_assert_int_eq(marv_node_on_frame(&g_node, &o, 10u), MARV_OK); /* before init */
    ck_assert_int_eq(marv_node_on_frame(&g_node, &h, 5u), MARV_OK);
    o = odom_frame(&s, 0u);
    ck_assert_int_eq(marv_node_on_frame(&g_node, &o, 1500000u), MARV_OK);
    h = hitch_frame(&s);
    ck_assert_int_eq(marv_node_on_frame(&g_node, &h, 1400000u), MARV_OK); /* backwards */
    ck_assert_uint_eq(g_node.hitch_rx_us, 1500000u);
    ck_assert_uint_eq(marv_node_rx_stats(&g_node, 0)->accepted, 2u);
    ck_assert_uint_eq(marv_node_rx_stats(&g_node, 1)->accepted, 2u);
}
END_TEST

START_TEST(test_steps_for)
{
    uint32_t n = 0u;
    ck_assert_int_eq(marv_node_steps_for(91.0f, 100u, &n), MARV_OK);
    ck_assert_uint_eq(n, 910u);
    ck_assert_int_eq(marv_node_steps_for(90.05f, 100u, &n), MARV_OK);
    ck_assert_uint_eq(n, 901u); /* rounded up */
    ck_assert_int_eq(marv_node_steps_for(1.0f, 20u, &n), MARV_OK);
    ck_assert_uint_eq(n, 50u);
    ck_assert_int_eq(marv_node_steps_for(0.0f, 100u, &n), MARV_E_RANGE);
    ck_assert_int_eq(marv_node_steps_for(NAN, 100u, &n), MARV_E_RANGE);
    ck_assert_int_eq(marv_node_steps_for(1.0f, 0u, &n), MARV_E_RANGE);
    ck_assert_int_eq(marv_node_steps_for(1e9f, 100u, &n), MARV_E_RANGE);
    ck_assert_int_eq(marv_node_steps_for(1.0f, 100u, NULL), MARV_E_NULL);
}
END_TEST

static Suite *suite(void)
{
    Suite *s = suite_create("node");
    TCase *tc = tcase_create("node");
    tcase_add_test(tc, test_init_rejects);
    tcase_add_test(tc, test_protocol_facts_applied);
    tcase_add_test(tc, test_boot_heartbeats_and_startup_timeout);
    tcase_add_test(tc, test_uptime_long_run);
    tcase_add_test(tc, test_lock_and_sync_schedule);
    tcase_add_test(tc, test_window_lead);
    tcase_add_test(tc, test_follows_sensor_phase);
    tcase_add_test(tc, test_free_running);
    tcase_add_test(tc, test_stall_then_stale_fault);
    tcase_add_test(tc, test_burst_sample_times);
    tcase_add_test(tc, test_bad_frames_rejected_and_counted);
    tcase_add_test(tc, test_other_ids_ignored);
    tcase_add_test(tc, test_stop_frame_latches);
    tcase_add_test(tc, test_drive_estop_latches);
    tcase_add_test(tc, test_hitch_invalid_goes_stale);
    tcase_add_test(tc, test_tick_wrap);
    tcase_add_test(tc, test_interrupted_run_is_not_resumed);
    tcase_add_test(tc, test_start_holdoff_sees_the_drive_time_out);
    tcase_add_test(tc, test_drive_timeout_while_running_latches);
    tcase_add_test(tc, test_end_after_max_steps);
    tcase_add_test(tc, test_shutdown);
    tcase_add_test(tc, test_overrun_skips);
    tcase_add_test(tc, test_outbox_one_at_a_time);
    tcase_add_test(tc, test_command_is_the_controllers);
    tcase_add_test(tc, test_sync_must_fit_the_period);
    tcase_add_test(tc, test_short_period_stall_goes_stale);
    tcase_add_test(tc, test_lock_timeout_starts);
    tcase_add_test(tc, test_shutdown_while_waiting);
    tcase_add_test(tc, test_stop_before_start);
    tcase_add_test(tc, test_receive_times_clamped);
    tcase_add_test(tc, test_steps_for);
    suite_add_tcase(s, tc);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(suite());
    int failed;
    srunner_run_all(sr, CK_NORMAL);
    failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed == 0 ? 0 : 1;
}
