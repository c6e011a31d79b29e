/* The marv controller node: frames in, controller step, frames out. See marv/marv_node.h. */
#include "marv/marv_node.h"

#include <string.h>

#include "marv/marv_math.h"

#define US_PER_MS 1000u
#define MAX_SYNC_WINDOW_US 100000u
#define MAX_SYNC_LEAD_US 50000u
#define MAX_PERIOD_MS 10000u
#define STOP_SOURCE_FRAME 1u
#define STOP_SOURCE_ESTOP 2u
#define STOP_SOURCE_DRIVE_FAULT 3u
#define MAX_PHASE_STEP_US 2000u /* the schedule follows the sensors' phase by at most this a step */
#define MAX_HOLDOFF_US 10000000u


int marv_node_fit_sync(marv_node_config *cfg)
{
    uint32_t p;
    if (cfg == NULL) {
        return MARV_E_NULL;
    }
    if (cfg->ctrl.period_ms == 0u || cfg->ctrl.period_ms > MAX_PERIOD_MS) {
        return MARV_NODE_E_PERIOD;
    }
    p = cfg->ctrl.period_ms * US_PER_MS;
    /* 25 ms and 10 ms with the paper's 100 ms and the sensors' 20 ms; a quarter and a tenth of
     * shorter periods */
    cfg->sync_window_us = p / 4u < 25000u ? p / 4u : 25000u;
    cfg->sync_lead_us = p / 10u < 10000u ? p / 10u : 10000u;
    return MARV_OK;
}

int marv_node_steps_for(marv_real seconds, uint32_t period_ms, uint32_t *steps)
{
    if (steps == NULL) {
        return MARV_E_NULL;
    }
    if (!marv_isfinite(seconds) || !marv_gt(seconds, MARV_R(0.0)) || period_ms == 0u) {
        return MARV_E_RANGE;
    }
#if MARV_FIXED
    /* seconds * 1000 saturates beyond 32.8 s as a scalar: the whole milliseconds in an integer
     * (seconds < 32768 s, 9.1 h: at most 32,767,999 ms, at most as many steps, far below 4e9)
     * and the rest, [0, 1) ms, as a scalar (exact: a fraction times 1000 is a Q16.16 value).
     * A rest up to 0.5 LSB of `seconds` (500/65536 ms) is the literal's rounding, not a
     * duration: 90.05 s (90.0500031 as Q16.16) is 90,050 ms, not a step more. */
    {
        const int32_t whole_s = marv_trunc_i32(seconds); /* 0..32767 */
        const marv_real frac_ms =
            marv_mul(marv_sub(seconds, marv_from_int(whole_s)), MARV_R(1000.0)); /* [0, 1000) */
        const int32_t part_ms = marv_trunc_i32(frac_ms); /* 0..999 */
        const marv_real rest_ms = marv_sub(frac_ms, marv_from_int(part_ms)); /* [0, 1) */
        const uint32_t ms = ((uint32_t)whole_s * 1000u) + (uint32_t)part_ms;
        *steps = ms / period_ms;
        /* MARV_R(0.00762939453125) is exactly 500 LSB */
        if (marv_gt(rest_ms, MARV_R(0.00762939453125)) || (ms % period_ms) != 0u) {
            *steps += 1u; /* rounded up: the last step at or after `seconds` */
        }
    }
#else
    {
        const marv_real n = marv_div(marv_mul(seconds, MARV_R(1000.0)),
                                     marv_from_float((float)period_ms), MARV_R(4.0e9));
        if (!marv_lt(n, MARV_R(4.0e9))) {
            return MARV_E_RANGE;
        }
        /* n in (0, 4e9): beyond int32_t, so through float to unsigned (float build only) */
        *steps = (uint32_t)marv_to_float(n);
        if (marv_lt(marv_from_float((float)*steps), n)) {
            *steps += 1u; /* rounded up: the last step at or after `seconds` */
        }
    }
#endif
    return MARV_OK;
}

int marv_node_default_config(marv_node_config *cfg)
{
    int rc;
    if (cfg == NULL) {
        return MARV_E_NULL;
    }
    (void)memset(cfg, 0, sizeof(*cfg));
    rc = marv_controller_default_config(&cfg->ctrl);
    cfg->max_steps = 0u;
    cfg->sync_window_us = 25000u;
    cfg->sync_lead_us = 10000u;
    cfg->lock_timeout_us = 200000u;
    cfg->startup_timeout_us = 10000000u;
    cfg->rx_sample_times = 0u;
    cfg->stop_frames = 3u;
    return rc;
}

static uint32_t ms_boot(marv_node *n, uint64_t t);
static void clock_start(marv_node_ms_clock *c, uint64_t origin_us);

/* ------------------------------------------------------------------------ outbox */
/* x * 1000 rounded (halves away from zero), saturated to [lo, hi]: the bus's milli-units (mm,
 * mm/s, mrad/s, milli-gains). */
static int32_t milli_sat(marv_real x, int32_t lo, int32_t hi)
{
#if MARV_FIXED
    /* x * 1000 saturates at +-32768 as a scalar: the whole units (|x| <= 32767) and the
     * fraction's milli-units (exact: a fraction times 1000 is a Q16.16 value) apart, in int32 */
    const int32_t whole = marv_trunc_i32(x);
    const marv_real frac = marv_sub(x, marv_from_int(whole));
    const int32_t m =
        (whole * 1000) + marv_round_sat_i32(marv_mul(frac, MARV_R(1000.0)), -1000, 1000);
    return (m < lo) ? lo : ((m > hi) ? hi : m); /* |m| <= 32,768,000 */
#else
    return marv_round_sat_i32(marv_mul(x, MARV_R(1000.0)), lo, hi);
#endif
}

static void push(marv_node *n, const marv_can_frame *f)
{
    if (n->out_n >= MARV_NODE_OUTBOX) {
        n->st.outbox_dropped++;
        return;
    }
    n->outbox[(n->out_head + n->out_n) % MARV_NODE_OUTBOX] = *f;
    n->out_n++;
}

static void push_command(marv_node *n, marv_real vl, marv_real vr, int enable)
{
    marv_msg_wheel_cmd c;
    marv_can_frame f;
    c.left_mm_s = milli_sat(vl, -32768, 32767);
    c.right_mm_s = milli_sat(vr, -32768, 32767);
    c.enable = (uint8_t)(enable ? 1u : 0u);
    c.counter = n->c_cmd;
    n->c_cmd = marv_proto_counter_next(n->c_cmd);
    if (marv_proto_pack_wheel_cmd(&c, &f) == MARV_OK) {
        push(n, &f);
    }
}

static int32_t milli(marv_real x) { return milli_sat(x, -1000000, 1000000); }

static void push_status(marv_node *n, const marv_controller_outputs *o)
{
    marv_msg_ctrl_status1 s1;
    marv_msg_ctrl_status2 s2;
    marv_can_frame f;
    s1.faults = o->faults;
    s1.cross_track_mm = milli(o->cross_track_m);
    s1.u0ref_mm_s = milli(o->u0_cmd);
    s1.mode = (uint8_t)o->mode;
    s1.counter = n->c_st1;
    n->c_st1 = marv_proto_counter_next(n->c_st1);
    if (marv_proto_pack_ctrl_status1(&s1, &f) == MARV_OK) {
        push(n, &f);
    }
    s2.w0ref_mrad_s = milli(o->w0_cmd);
    s2.k1_milli = milli(o->gains.K1);
    s2.ku_milli = milli(o->gains.ku);
    s2.kw_milli = milli(o->gains.kw);
    s2.counter = n->c_st2;
    n->c_st2 = marv_proto_counter_next(n->c_st2);
    if (marv_proto_pack_ctrl_status2(&s2, &f) == MARV_OK) {
        push(n, &f);
    }
}

static uint8_t heartbeat_state(const marv_node *n)
{
    switch (n->st.state) {
    case MARV_NODE_WAITING:
    case MARV_NODE_LOCKING:
        return MARV_PROTO_STATE_BOOT;
    case MARV_NODE_RUNNING:
        if (n->out.mode == MARV_MODE_FAULT) {
            return MARV_PROTO_STATE_FAULT;
        }
        return n->out.mode == MARV_MODE_DONE ? MARV_PROTO_STATE_STOPPED
                                              : MARV_PROTO_STATE_OPERATIONAL;
    case MARV_NODE_ENDED:
    default:
        return MARV_PROTO_STATE_STOPPED;
    }
}

static void push_heartbeat(marv_node *n, uint64_t now_us)
{
    marv_msg_heartbeat hb;
    marv_can_frame f;
    hb.node_id = MARV_PROTO_NODE_CONTROLLER;
    hb.state = heartbeat_state(n);
    hb.uptime_ms = ms_boot(n, now_us);
    hb.counter = n->c_hb;
    n->c_hb = marv_proto_counter_next(n->c_hb);
    if (marv_proto_pack_heartbeat(&hb, &f) == MARV_OK) {
        push(n, &f);
    }
}

/* ------------------------------------------------------------------------ init */
static int check_config(const marv_node_config *cfg)
{
    uint64_t period_us;
    if (cfg->sync_window_us > MAX_SYNC_WINDOW_US || cfg->sync_lead_us > MAX_SYNC_LEAD_US) {
        return MARV_NODE_E_SYNC;
    }
    if (cfg->ctrl.period_ms == 0u || cfg->ctrl.period_ms > MAX_PERIOD_MS) {
        return MARV_NODE_E_PERIOD;
    }
    /* the window and the lead fit in a period, with room for two phase moves: a step that
     * waited for the window's end is then still in its own period (not an overrun) */
    period_us = (uint64_t)cfg->ctrl.period_ms * US_PER_MS;
    if ((uint64_t)cfg->sync_window_us + cfg->sync_lead_us + (uint64_t)2u * MAX_PHASE_STEP_US >=
        period_us) {
        return MARV_NODE_E_SYNC;
    }
    if (cfg->lock_timeout_us == 0u || cfg->startup_timeout_us == 0u) {
        return MARV_NODE_E_TIMEOUT;
    }
    if (cfg->stop_frames < 1u || cfg->stop_frames > MARV_NODE_MAX_STOP_FRAMES) {
        return MARV_NODE_E_STOP_FRAMES;
    }
    if (cfg->start_holdoff_us > MAX_HOLDOFF_US) {
        return MARV_NODE_E_HOLDOFF;
    }
    return MARV_OK;
}

static int reset_stream_state(marv_node *n)
{
    int rc = marv_proto_checker_init_default(&n->chk_odom, MARV_PROTO_ID_WHEEL_ODOM);
    if (rc == MARV_OK) {
        rc = marv_proto_checker_init_default(&n->chk_hitch, MARV_PROTO_ID_HITCH);
    }
    if (rc == MARV_OK) {
        rc = marv_proto_stamper_init_default(&n->st_odom, MARV_PROTO_ID_WHEEL_ODOM);
    }
    if (rc == MARV_OK) {
        rc = marv_proto_stamper_init_default(&n->st_hitch, MARV_PROTO_ID_HITCH);
    }
    return rc;
}

int marv_node_init(marv_node *node, const marv_node_config *cfg, uint64_t now_us)
{
    static const uint32_t zero_ticks[2] = {0u, 0u};
    uint32_t zero_hitch[MARV_MAX_TRAILERS + 1];
    const uint32_t half = (uint32_t)1u << (MARV_PROTO_TICKS_BITS - 1u);
    int rc;
    int i;
    if (node == NULL || cfg == NULL) {
        return MARV_E_NULL;
    }
    (void)memset(node, 0, sizeof(*node));
    rc = check_config(cfg);
    if (rc != MARV_OK) {
        return rc;
    }
    node->cfg = *cfg;
    /* the bus carries 24-bit tick counters: the estimator unwraps them at that width */
    node->cfg.ctrl.est.counter_bits = MARV_PROTO_TICKS_BITS;
    if (node->cfg.ctrl.est.max_tick_step >= half) {
        node->cfg.ctrl.est.max_tick_step = half - 1u;
    }
    for (i = 0; i <= MARV_MAX_TRAILERS; ++i) {
        zero_hitch[i] = node->cfg.ctrl.est.hitch_zero[i > 0 ? i - 1 : 0];
    }
    /* validate everything the controller checks, with the start pose, once now */
    rc = marv_controller_init(&node->ctrl, &node->cfg.ctrl, 0u, &node->cfg.start_tractor,
                              node->cfg.start_gamma, zero_ticks, zero_hitch);
    if (rc != MARV_OK) {
        (void)memset(node, 0, sizeof(*node));
        return rc;
    }
    rc = reset_stream_state(node);
    if (rc != MARV_OK) {
        (void)memset(node, 0, sizeof(*node));
        return rc;
    }
    node->period_us = node->cfg.ctrl.period_ms * US_PER_MS;
    node->boot_us = now_us;
    node->last_rx_us = now_us;
    clock_start(&node->clk_boot, now_us);
    node->next_hb_us = now_us; /* a BOOT heartbeat at the first poll */
    node->st.state = MARV_NODE_WAITING;
    node->st.ctrl_rc = MARV_OK;
    node->ready = 1;
    return MARV_OK;
}

/* ------------------------------------------------------------------------ receive */
static void latch_stop(marv_node *n, uint8_t source)
{
    if (!n->st.stop_latched) {
        n->st.stop_latched = 1u;
        n->st.stop_source = source;
    }
}

/* floor((t - origin) / 1000) modulo 2^32 with 32-bit divisions: t - base stays below 2^31 us
 * (the base moves forward by whole milliseconds when it gets there, a 64-bit division once in
 * ~35 minutes); a time before the base (not expected: every time passed in is at least the
 * one that set the base) takes the exact 64-bit way. */
static uint32_t clock_ms(marv_node_ms_clock *c, uint64_t t)
{
    uint64_t d;
    if (t < c->base_us) {
        const uint64_t back = c->base_us - t;
        return c->base_ms - (uint32_t)marv_u64_div(back + (US_PER_MS - 1u), US_PER_MS);
    }
    d = t - c->base_us;
    if (d >= 0x80000000u) {
        const uint64_t whole = marv_u64_div(d, US_PER_MS);
        c->base_us += whole * US_PER_MS;
        c->base_ms += (uint32_t)whole;
        d = t - c->base_us;
    }
    return c->base_ms + (uint32_t)d / US_PER_MS;
}

static void clock_start(marv_node_ms_clock *c, uint64_t origin_us)
{
    c->base_us = origin_us;
    c->base_ms = 0u;
}

/* Milliseconds of the checkers' clock (since init) and of the controller's (since the epoch;
 * 0 before the start). */
static uint32_t ms_boot(marv_node *n, uint64_t t)
{
    return t > n->boot_us ? clock_ms(&n->clk_boot, t) : 0u;
}

static uint32_t ms_epoch(marv_node *n, uint64_t t)
{
    if (n->st.state != MARV_NODE_RUNNING || t <= n->st.epoch_us) {
        return 0u;
    }
    return clock_ms(&n->clk_epoch, t);
}

static uint32_t sample_ms(marv_node *n, marv_proto_stamper *s, const marv_can_frame *f,
                          uint64_t rx)
{
    const uint32_t t = ms_epoch(n, rx);
    if (n->st.state != MARV_NODE_RUNNING) {
        return 0u; /* the stampers start again at the epoch */
    }
    return n->cfg.rx_sample_times ? t : marv_proto_stamper_update(s, f, t);
}

static int take_odom(marv_node *n, const marv_can_frame *f, uint64_t rx)
{
    marv_msg_wheel_odom od;
    int rc = marv_proto_checker_check(&n->chk_odom, f, ms_boot(n, rx));
    if (rc != MARV_OK) {
        return rc;
    }
    rc = marv_proto_unpack_wheel_odom(f, &od);
    if (rc != MARV_OK) {
        return rc;
    }
    n->ticks[0] = od.left_ticks;
    n->ticks[1] = od.right_ticks;
    n->have_odom = 1u;
    n->new_odom = 1u;
    n->n_odom++;
    n->odom_rx_us = rx;
    n->odom_ms = sample_ms(n, &n->st_odom, f, rx);
    if (od.estop != 0u) {
        latch_stop(n, STOP_SOURCE_ESTOP);
    }
    if (od.drive_fault != 0u) {
        latch_stop(n, STOP_SOURCE_DRIVE_FAULT);
    }
    if (n->st.state == MARV_NODE_WAITING || n->st.state == MARV_NODE_LOCKING) {
        if (od.cmd_timeout != 0u) {
            n->st.drive_timeout_before_start = 1u; /* someone else's run ended without a stop */
        }
    } else if (n->st.state == MARV_NODE_RUNNING) {
        if (od.cmd_timeout != 0u) {
            n->st.drive_timeouts++;
        }
        if (od.cmd_timeout && n->out.enable) {
            /* commanded, and stopped on its own: for how long? */
            if (!n->dt_active) {
                n->dt_active = 1u;
                n->dt_since_us = rx;
            } else if (rx - n->dt_since_us >= MARV_NODE_DRIVE_TIMEOUT_US &&
                       !n->st.drive_timeout_latched) {
                n->st.drive_timeout_latched = 1u;
                n->trip |= MARV_FAULT_DRIVE_TIMEOUT;
            } else {
                /* being timed, not yet MARV_NODE_DRIVE_TIMEOUT_US (or latched): nothing to do */
            }
        } else {
            n->dt_active = 0u;
        }
    } else {
        /* MARV_NODE_ENDED: the drive's timeout flag is no longer acted on */
    }
    return MARV_OK;
}

static int take_hitch(marv_node *n, const marv_can_frame *f, uint64_t rx)
{
    marv_msg_hitch h;
    const int nt = n->cfg.ctrl.chain.n_trailers;
    int i;
    int rc = marv_proto_checker_check(&n->chk_hitch, f, ms_boot(n, rx));
    if (rc != MARV_OK) {
        return rc;
    }
    rc = marv_proto_unpack_hitch(f, &h);
    if (rc != MARV_OK) {
        return rc;
    }
    for (i = 1; i <= nt && i <= (int)MARV_PROTO_HITCH_MAX; ++i) {
        if ((((unsigned)h.valid >> ((unsigned)i - 1u)) & 1u) == 0u) {
            /* an invalid reading is no reading: it goes stale and the supervisor stops */
            n->st.hitch_invalid++;
            return MARV_NODE_E_HITCH_INVALID;
        }
    }
    for (i = 1; i <= nt && i <= (int)MARV_PROTO_HITCH_MAX; ++i) {
        n->hitch[i] = h.count[i - 1];
    }
    n->have_hitch = 1u;
    n->new_hitch = 1u;
    n->n_hitch++;
    n->hitch_rx_us = rx;
    n->hitch_ms = sample_ms(n, &n->st_hitch, f, rx);
    return MARV_OK;
}

int marv_node_on_frame(marv_node *node, const marv_can_frame *frame, uint64_t rx_us)
{
    uint64_t rx_t = rx_us;
    int rc;
    if (node == NULL || frame == NULL) {
        return MARV_E_NULL;
    }
    if (!node->ready) {
        return MARV_NODE_E_NOT_INIT;
    }
    if (rx_t < node->last_rx_us) {
        rx_t = node->last_rx_us; /* the receive clock never runs backwards */
    }
    node->last_rx_us = rx_t;
    switch (frame->id) {
    case MARV_PROTO_ID_WHEEL_ODOM:
        rc = take_odom(node, frame, rx_t);
        break;
    case MARV_PROTO_ID_HITCH:
        rc = take_hitch(node, frame, rx_t);
        break;
    case MARV_PROTO_ID_STOP: {
        marv_msg_stop s;
        rc = marv_proto_unpack_stop(frame, &s);
        if (rc == MARV_OK && s.request) {
            latch_stop(node, STOP_SOURCE_FRAME);
        }
        break;
    }
    default:
        node->st.ignored++;
        return MARV_NODE_IGNORED;
    }
    if (rc == MARV_OK && node->st.state == MARV_NODE_WAITING && node->have_odom &&
        node->have_hitch && node->cfg.sync_window_us > 0u &&
        rx_t - node->boot_us >= node->cfg.start_holdoff_us) {
        /* the first pair: the counters the estimator starts from; now one more fresh pair */
        node->st.state = MARV_NODE_LOCKING;
        node->lock_until_us = rx_t + node->cfg.lock_timeout_us;
        node->lock_n_odom = node->n_odom;
        node->lock_n_hitch = node->n_hitch;
    }
    return rc;
}

/* ------------------------------------------------------------------------ steps */
static void begin_end(marv_node *n, uint64_t now_us)
{
    uint32_t i;
    for (i = 0u; i < n->cfg.stop_frames; ++i) {
        push_command(n, MARV_R(0.0), MARV_R(0.0), 0);
    }
    n->st.state = MARV_NODE_ENDED;
    push_heartbeat(n, now_us);
    n->next_hb_us = now_us + MARV_NODE_HEARTBEAT_US;
    n->ending_sent = 1u;
}

static void start_clock(marv_node *n, uint64_t now_us)
{
    int rc;
    n->st.epoch_us = now_us;
    n->sched_us = now_us;
    n->st.phase_us = 0;
    clock_start(&n->clk_epoch, now_us);
    n->k = 0u;
    n->odom_ms = 0u;
    n->hitch_ms = 0u;
    (void)marv_proto_stamper_init_default(&n->st_odom, MARV_PROTO_ID_WHEEL_ODOM);
    (void)marv_proto_stamper_init_default(&n->st_hitch, MARV_PROTO_ID_HITCH);
    rc = marv_controller_init(&n->ctrl, &n->cfg.ctrl, 0u, &n->cfg.start_tractor,
                              n->cfg.start_gamma, n->ticks, n->hitch);
    if (rc == MARV_OK) {
        rc = marv_controller_start(&n->ctrl);
    }
    if (rc == MARV_OK && n->st.drive_timeout_before_start && !n->cfg.ack_interrupted) {
        /* a restart after a controller died mid-run: locked on the sensors, but stopped */
        marv_controller_trip(&n->ctrl, MARV_FAULT_INTERRUPTED);
        n->st.start_refused = 1u;
    }
    if (rc != MARV_OK) {
        /* validated at init, so only an impossible counter state gets here: end safely */
        n->st.ctrl_rc = rc;
        n->st.start_failed = 1u;
        begin_end(n, now_us);
        return;
    }
    n->st.state = MARV_NODE_RUNNING;
}

static void run_step(marv_node *n, uint64_t now_us, uint64_t deadline_us)
{
    marv_controller_inputs in;
    int i;
    if (n->st.stop_latched != 0u) {
        marv_controller_request_stop(&n->ctrl);
    }
    if (n->trip != 0u) {
        marv_controller_trip(&n->ctrl, n->trip);
        n->trip = 0u;
    }
    (void)memset(&in, 0, sizeof(in));
    in.have_wheel = n->new_odom;
    in.wheel_time_ms = n->odom_ms;
    in.left_ticks = n->ticks[0];
    in.right_ticks = n->ticks[1];
    in.have_hitch = n->new_hitch;
    in.hitch_time_ms = n->hitch_ms;
    for (i = 1; i <= MARV_MAX_TRAILERS; ++i) {
        in.hitch_counts[i] = n->hitch[i];
    }
    n->new_odom = 0u;
    n->new_hitch = 0u;
    /* the step's clock is the time it runs: every sample is stamped at or before it */
    n->st.ctrl_rc = marv_controller_step(&n->ctrl, ms_epoch(n, now_us), &in, &n->out);
    push_command(n, n->out.v_left_mps, n->out.v_right_mps, n->out.enable);
    push_status(n, &n->out);
    n->st.steps++;
    n->st.last_deadline_us = deadline_us;
    n->st.last_step_us = now_us;
    n->k++;
    if (n->cfg.max_steps > 0u && n->st.steps >= n->cfg.max_steps) {
        begin_end(n, now_us);
    }
}

static uint64_t deadline_of(const marv_node *n, uint32_t k)
{
    return n->sched_us + (uint64_t)k * n->period_us;
}

/* The schedule follows the sensors' phase: the pair that made step k due completed at p
 * (its later frame's receive time); e = p - d is how far from its deadline. A quarter of it,
 * at most MAX_PHASE_STEP_US a step, moves every later deadline, so the pairs settle on the
 * deadlines, in the middle of the window, whatever phase the start had (a lock pair that
 * came in a burst) and whatever the drift between this clock and the sensors'. */
static void follow_phase(marv_node *n, uint64_t d)
{
    const uint64_t p = n->odom_rx_us > n->hitch_rx_us ? n->odom_rx_us : n->hitch_rx_us;
    int64_t e;
    int64_t c;
    if (p >= d) {
        if (p - d > n->cfg.sync_window_us) {
            return;
        }
        const uint64_t ahead = p - d;
        e = (int64_t)ahead;
    } else {
        if (d - p > n->cfg.sync_lead_us) {
            return;
        }
        const uint64_t behind = d - p;
        e = -(int64_t)behind;
    }
    c = e / 4;
    if (c > (int64_t)MAX_PHASE_STEP_US) {
        c = (int64_t)MAX_PHASE_STEP_US;
    } else if (c < -(int64_t)MAX_PHASE_STEP_US) {
        c = -(int64_t)MAX_PHASE_STEP_US;
    } else {
        /* the correction is within +-MAX_PHASE_STEP_US: kept as it is */
    }
    if (c < 0 && n->sched_us < (uint64_t)(-c) + n->period_us) {
        return; /* the schedule's origin stays above one period: no deadline minus the lead
                   can wrap (a clock that starts near 0, an early phase) */
    }
    n->sched_us = c >= 0 ? n->sched_us + (uint64_t)c : n->sched_us - (uint64_t)(-c);
    n->st.phase_us += (int32_t)c;
}

/* Runs what is due at now_us; returns the time of the next event of the state machine. */
static uint64_t node_advance(marv_node *n, uint64_t now_us)
{
    uint64_t d;
    if (n->shutdown && n->st.state != MARV_NODE_ENDED) {
        begin_end(n, now_us);
    }
    switch (n->st.state) {
    case MARV_NODE_WAITING:
        if (n->have_odom && n->have_hitch) {
            /* free-running: no lock; else the next frame after the hold-off starts it */
            const uint64_t earliest = n->boot_us + n->cfg.start_holdoff_us;
            if (now_us < earliest) {
                return earliest;
            }
            if (n->cfg.sync_window_us == 0u) {
                start_clock(n, now_us);
                break;
            }
            return UINT64_MAX;
        }
        if (!n->st.startup_timeout) {
            const uint64_t limit = n->boot_us + n->cfg.startup_timeout_us;
            if (now_us >= limit) {
                n->st.startup_timeout = 1u;
            } else {
                return limit;
            }
        }
        return UINT64_MAX;
    case MARV_NODE_LOCKING:
        if ((n->n_odom > n->lock_n_odom && n->n_hitch > n->lock_n_hitch) ||
            now_us >= n->lock_until_us) {
            start_clock(n, now_us);
            break;
        }
        return n->lock_until_us;
    case MARV_NODE_RUNNING:
    case MARV_NODE_ENDED:
    default:
        break;
    }
    if (n->st.state != MARV_NODE_RUNNING) {
        return UINT64_MAX;
    }
    d = deadline_of(n, n->k);
    if (now_us > d && now_us - d > n->period_us) {
        /* an overrun: skip the missed periods rather than run them on old data */
        const uint32_t k_now = (uint32_t)marv_u64_div(now_us - n->sched_us, (uint32_t)n->period_us);
        n->st.skipped_periods += k_now - n->k;
        n->k = k_now;
        n->just_skipped = 1u;
        d = deadline_of(n, n->k);
    }
    if (n->cfg.sync_window_us == 0u || n->k == 0u) {
        if (now_us >= d) {
            run_step(n, now_us, d);
        }
    } else {
        const uint64_t open = d - n->cfg.sync_lead_us;
        const uint64_t close = d + n->cfg.sync_window_us;
        /* cppcheck-suppress misra-c2012-10.3 ; the value of a C99 comparison (int 0 or 1) stored unchanged in an int flag: marv keeps its flags as int 0/1 throughout its interfaces, not bool */
        const int fresh = n->odom_rx_us >= open && n->hitch_rx_us >= open && n->n_odom > 0u &&
                          n->n_hitch > 0u;
        if (now_us >= close || (now_us >= open && fresh)) {
            if (!fresh) {
                n->st.sync_timeouts++;
            } else if (!n->just_skipped) {
                follow_phase(n, d);
            } else {
                /* fresh pair after a skipped step: the phase is not followed this time */
            }
            n->just_skipped = 0u;
            run_step(n, now_us, d);
        }
    }
    if (n->st.state != MARV_NODE_RUNNING) {
        return UINT64_MAX;
    }
    d = deadline_of(n, n->k);
    return (n->cfg.sync_window_us == 0u) ? d : d + n->cfg.sync_window_us;
}

int marv_node_poll(marv_node *node, uint64_t now_us, marv_can_frame *out, size_t max,
                   uint64_t *next_us)
{
    uint64_t next;
    size_t k = 0u;
    if (node == NULL || (out == NULL && max > 0u)) {
        return MARV_E_NULL;
    }
    if (!node->ready) {
        return MARV_NODE_E_NOT_INIT;
    }
    next = node_advance(node, now_us);
    if (now_us >= node->next_hb_us) {
        push_heartbeat(node, now_us);
        node->next_hb_us += MARV_NODE_HEARTBEAT_US;
        if (node->next_hb_us <= now_us) {
            node->next_hb_us = now_us + MARV_NODE_HEARTBEAT_US;
        }
    }
    if (node->next_hb_us < next) {
        next = node->next_hb_us;
    }
    while (k < max && node->out_n > 0u) {
        out[k] = node->outbox[node->out_head];
        k++;
        node->out_head = (node->out_head + 1u) % MARV_NODE_OUTBOX;
        node->out_n--;
    }
    if (node->out_n > 0u) {
        next = now_us;
    }
    if (next_us != NULL) {
        *next_us = next;
    }
    return (int)k;
}

void marv_node_shutdown(marv_node *node)
{
    if (node != NULL) {
        node->shutdown = 1u;
    }
}

int marv_node_finished(const marv_node *node)
{
    return node != NULL && node->ready && node->st.state == MARV_NODE_ENDED &&
           node->out_n == 0u;
}

const marv_node_status *marv_node_get_status(const marv_node *node)
{
    return node != NULL ? &node->st : NULL;
}

const marv_controller_outputs *marv_node_last_outputs(const marv_node *node)
{
    return (node != NULL && node->st.steps > 0u) ? &node->out : NULL;
}

const marv_proto_rx_stats *marv_node_rx_stats(const marv_node *node, int which)
{
    if (node == NULL) {
        return NULL;
    }
    if (which == 0) {
        return &node->chk_odom.stats;
    }
    return which == 1 ? &node->chk_hitch.stats : NULL;
}
