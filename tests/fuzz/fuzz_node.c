/* libFuzzer target: the controller node (marv_node_on_frame + marv_node_poll) with the frame
 * decoders and checkers behind it, on a sequence of received frames (format: fuzz_node.h).
 *
 * The node starts from a valid configuration (the paper's, as tests/unit/test_node.c sets it up,
 * with the variations of the header byte). Each record advances the bus clock; the harness polls
 * the node at every time it asked for (next_us) up to the frame's arrival, as a target's loop
 * does (at most POLLS_PER_RECORD times, POLL_BUDGET in all: beyond that the target is late, an
 * overrun), hands the frame over, and polls again (unless the record says a burst goes on).
 * At the end it polls two more seconds, shuts the node down and polls it to the end.
 * -DFUZZ_NODE_TRACE prints what each input did (steps, modes, faults, counters): how the seeds
 * in corpus/node were checked.
 *
 * Invariants checked after every call (a violation aborts, see fuzz_check.h):
 *  - return codes: on_frame only the documented codes; poll 0..max frames, next_us >= now.
 *  - every frame out: an identifier of the node (WHEEL_CMD, CTRL_STATUS1/2, its heartbeat),
 *    DLC 8, a valid CRC, unpacks, and packs back to the same bytes (no stray bits); each
 *    identifier's alive counter steps by one (unless the outbox dropped frames).
 *  - a step's outputs are finite; the command is zero in every mode but FOLLOWING, enabled in
 *    FOLLOWING/STOPPING only; in FOLLOWING |u0|, |w0| within the configured limits
 *    (u_max/w_max with curvature saturation, the plausibility limits with saturation off) and
 *    the wheel speeds within |u0| + |w0| track/2; the WHEEL_CMD frame carries those speeds.
 *  - the STOP latch: once set it never clears (nor its source changes), no later step is in
 *    FOLLOWING, and every WHEEL_CMD queued after it is zero.
 *  - the status: counters (and the receive statistics) never decrease, the state only moves
 *    forward, at most one step per poll, steps <= max_steps; sticky flags stay set.
 *  - the end: after ENDED only STOPPED heartbeats come out; after a shutdown two polls finish
 *    the node, and every end frame (disabled zero WHEEL_CMD) came out.
 *  - heartbeats: node 1, a known state, uptime never ahead of the node's clock and never going
 *    backwards.
 * White-box: the harness reads node.out_n (frames queued) to know which frames were queued
 * before and after an event; everything else goes through the public API. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "fuzz_check.h"
#include "fuzz_node.h"
#include "marv/marv_node.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define POLLS_PER_RECORD 32 /* polls at next_us between two records, at most */
#define POLL_BUDGET 1500     /* those polls in one input (the speed of the fuzzer), at most */
#define RX_STATS_FIELDS 9

typedef struct {
    marv_node node;
    marv_node_config cfg;
    uint64_t boot_us, t, poll_now, next_us;
    size_t max_out;
    int budget;                     /* polls at next_us left */
    /* what came out */
    uint64_t emerged;               /* frames handed out so far */
    int have_counter[4];            /* per output kind: a counter seen */
    uint8_t last_counter[4];
    int have_uptime;
    uint32_t last_uptime;
    uint32_t disabled_zero_cmds;    /* WHEEL_CMD frames with enable 0 and zero speeds */
    /* events */
    int latched;
    uint64_t latch_boundary;        /* frames from this index on were queued after the latch */
    int ended;
    uint64_t end_boundary;          /* frames from this index on were queued after the end */
    int shutdown;
    /* the WHEEL_CMD of the newest step: its index among the frames out, its contents */
    int expect_cmd;
    uint64_t expect_index;
    int32_t expect_left, expect_right;
    uint8_t expect_enable;
    marv_node_status prev;
    marv_proto_rx_stats prev_rx[2];
    unsigned modes_seen;            /* bit m: a step in mode m (FUZZ_NODE_TRACE) */
    uint32_t faults_seen;
} harness;

static harness H;

static uint64_t delta_us(uint16_t v)
{
    static const uint64_t unit[4] = {1u, 100u, 10000u, 1000000u};
    return (uint64_t)(v & 0x3FFFu) * unit[v >> 14];
}

static void rx_fields(const marv_proto_rx_stats *s, uint32_t f[RX_STATS_FIELDS])
{
    f[0] = s->accepted;
    f[1] = s->bad_id;
    f[2] = s->bad_len;
    f[3] = s->bad_crc;
    f[4] = s->repeated;
    f[5] = s->stale;
    f[6] = s->jump;
    f[7] = s->resyncs;
    f[8] = s->missed;
}

/* The status against the previous snapshot, then the snapshot taken. */
static void check_status(const char *where)
{
    const marv_node_status *s = marv_node_get_status(&H.node);
    const marv_node_status *p = &H.prev;
    int w;
    FUZZ_CHECK(s != NULL, "%s: no status", where);
    FUZZ_CHECK(s->state >= p->state && s->state <= MARV_NODE_ENDED,
               "%s: state %d after %d", where, (int)s->state, (int)p->state);
    FUZZ_CHECK(s->steps >= p->steps, "%s: steps %u after %u", where, s->steps, p->steps);
    FUZZ_CHECK(s->skipped_periods >= p->skipped_periods, "%s: skipped_periods went down", where);
    FUZZ_CHECK(s->sync_timeouts >= p->sync_timeouts, "%s: sync_timeouts went down", where);
    FUZZ_CHECK(s->hitch_invalid >= p->hitch_invalid, "%s: hitch_invalid went down", where);
    FUZZ_CHECK(s->drive_timeouts >= p->drive_timeouts, "%s: drive_timeouts went down", where);
    FUZZ_CHECK(s->ignored >= p->ignored, "%s: ignored went down", where);
    FUZZ_CHECK(s->outbox_dropped >= p->outbox_dropped, "%s: outbox_dropped went down", where);
    FUZZ_CHECK(!p->stop_latched || s->stop_latched, "%s: the STOP latch cleared", where);
    FUZZ_CHECK(!p->stop_latched || s->stop_source == p->stop_source,
               "%s: stop source %u became %u", where, p->stop_source, s->stop_source);
    FUZZ_CHECK(!s->stop_latched || (s->stop_source >= 1u && s->stop_source <= 3u),
               "%s: stop source %u", where, s->stop_source);
    FUZZ_CHECK(!p->startup_timeout || s->startup_timeout, "%s: startup_timeout cleared", where);
    FUZZ_CHECK(!p->start_failed || s->start_failed, "%s: start_failed cleared", where);
    FUZZ_CHECK(!s->start_failed, "%s: the controller refused a start (rc %d) from a valid "
               "configuration", where, s->ctrl_rc);
    FUZZ_CHECK(H.cfg.max_steps == 0u || s->steps <= H.cfg.max_steps,
               "%s: %u steps, max_steps %u", where, s->steps, H.cfg.max_steps);
    if (p->state >= MARV_NODE_RUNNING) {
        FUZZ_CHECK(s->epoch_us == p->epoch_us, "%s: the epoch moved", where);
    }
    if (s->steps > 0u) {
        FUZZ_CHECK(s->last_step_us >= p->last_step_us && s->last_step_us <= H.poll_now,
                   "%s: last step at %llu (before: %llu, now %llu)", where,
                   (unsigned long long)s->last_step_us, (unsigned long long)p->last_step_us,
                   (unsigned long long)H.poll_now);
        FUZZ_CHECK(s->last_step_us >= s->epoch_us, "%s: a step before the epoch", where);
        /* a step never runs before its window opens (its deadline, free-running and step 0) */
        FUZZ_CHECK(s->last_step_us + H.cfg.sync_lead_us >= s->last_deadline_us,
                   "%s: step %u at %llu, deadline %llu, lead %u", where, s->steps,
                   (unsigned long long)s->last_step_us, (unsigned long long)s->last_deadline_us,
                   H.cfg.sync_lead_us);
        FUZZ_CHECK(s->sync_timeouts <= s->steps, "%s: %u sync timeouts in %u steps", where,
                   s->sync_timeouts, s->steps);
    }
    FUZZ_CHECK((uint64_t)(s->phase_us < 0 ? -(int64_t)s->phase_us : (int64_t)s->phase_us) <=
                   2000u * (uint64_t)s->steps,
               "%s: phase moved %d us in %u steps", where, (int)s->phase_us, s->steps);
    for (w = 0; w < 2; ++w) {
        uint32_t a[RX_STATS_FIELDS], b[RX_STATS_FIELDS];
        int i;
        const marv_proto_rx_stats *rs = marv_node_rx_stats(&H.node, w);
        FUZZ_CHECK(rs != NULL, "%s: no rx stats %d", where, w);
        rx_fields(rs, a);
        rx_fields(&H.prev_rx[w], b);
        for (i = 0; i < RX_STATS_FIELDS; ++i) {
            FUZZ_CHECK(a[i] >= b[i], "%s: rx stats %d field %d went down (%u -> %u)", where, w, i,
                       b[i], a[i]);
        }
        H.prev_rx[w] = *rs;
    }
    H.prev = *s;
}

static int kind_of(uint32_t id)
{
    switch (id) {
    case MARV_PROTO_ID_WHEEL_CMD:
        return 0;
    case MARV_PROTO_ID_CTRL_STATUS1:
        return 1;
    case MARV_PROTO_ID_CTRL_STATUS2:
        return 2;
    case MARV_PROTO_ID_HEARTBEAT_BASE + MARV_PROTO_NODE_CONTROLLER:
        return 3;
    default:
        return -1;
    }
}

/* One frame handed out by poll. */
static void check_out_frame(const marv_can_frame *f)
{
    const uint64_t index = H.emerged++;
    const int kind = kind_of(f->id);
    marv_can_frame again;
    uint8_t counter = 0u;
    FUZZ_CHECK(kind >= 0, "frame out with identifier 0x%03X", (unsigned)f->id);
    FUZZ_CHECK(f->len == MARV_PROTO_DLC, "frame 0x%03X out with DLC %u", (unsigned)f->id,
               (unsigned)f->len);
    FUZZ_CHECK(marv_proto_frame_crc(f->id, f->data) == f->data[7], "frame 0x%03X: bad CRC",
               (unsigned)f->id);
    if (kind == 0) {
        marv_msg_wheel_cmd c;
        FUZZ_CHECK(marv_proto_unpack_wheel_cmd(f, &c) == MARV_OK, "WHEEL_CMD does not unpack");
        FUZZ_CHECK(marv_proto_pack_wheel_cmd(&c, &again) == MARV_OK, "WHEEL_CMD repack");
        counter = c.counter;
        if (c.enable == 0u && c.left_mm_s == 0 && c.right_mm_s == 0) {
            H.disabled_zero_cmds++;
        }
        if (H.latched && index >= H.latch_boundary) {
            FUZZ_CHECK(c.left_mm_s == 0 && c.right_mm_s == 0,
                       "WHEEL_CMD %d/%d mm/s queued after the STOP latch", (int)c.left_mm_s,
                       (int)c.right_mm_s);
        }
        if (H.expect_cmd && index == H.expect_index && H.prev.outbox_dropped == 0u) {
            FUZZ_CHECK(c.left_mm_s == H.expect_left && c.right_mm_s == H.expect_right &&
                           c.enable == H.expect_enable,
                       "WHEEL_CMD %d/%d/%u, the step's outputs say %d/%d/%u", (int)c.left_mm_s,
                       (int)c.right_mm_s, (unsigned)c.enable, (int)H.expect_left,
                       (int)H.expect_right, (unsigned)H.expect_enable);
        }
    } else if (kind == 1) {
        marv_msg_ctrl_status1 s;
        FUZZ_CHECK(marv_proto_unpack_ctrl_status1(f, &s) == MARV_OK, "CTRL_STATUS1 unpack");
        FUZZ_CHECK(marv_proto_pack_ctrl_status1(&s, &again) == MARV_OK, "CTRL_STATUS1 repack");
        FUZZ_CHECK(s.mode <= (uint8_t)MARV_MODE_FAULT, "CTRL_STATUS1 mode %u", (unsigned)s.mode);
        counter = s.counter;
    } else if (kind == 2) {
        marv_msg_ctrl_status2 s;
        FUZZ_CHECK(marv_proto_unpack_ctrl_status2(f, &s) == MARV_OK, "CTRL_STATUS2 unpack");
        FUZZ_CHECK(marv_proto_pack_ctrl_status2(&s, &again) == MARV_OK, "CTRL_STATUS2 repack");
        counter = s.counter;
    } else {
        marv_msg_heartbeat h;
        const uint32_t now_ms = (uint32_t)((H.poll_now - H.boot_us) / 1000u);
        FUZZ_CHECK(marv_proto_unpack_heartbeat(f, &h) == MARV_OK, "HEARTBEAT unpack");
        FUZZ_CHECK(marv_proto_pack_heartbeat(&h, &again) == MARV_OK, "HEARTBEAT repack");
        FUZZ_CHECK(h.node_id == MARV_PROTO_NODE_CONTROLLER, "heartbeat of node %u",
                   (unsigned)h.node_id);
        FUZZ_CHECK(h.state <= MARV_PROTO_STATE_FAULT, "heartbeat state %u", (unsigned)h.state);
        FUZZ_CHECK((uint32_t)(now_ms - h.uptime_ms) < 0x80000000u,
                   "heartbeat uptime %u ms ahead of the clock (%u ms)", h.uptime_ms, now_ms);
        FUZZ_CHECK(!H.have_uptime || (uint32_t)(h.uptime_ms - H.last_uptime) < 0x80000000u,
                   "heartbeat uptime went back: %u after %u", h.uptime_ms, H.last_uptime);
        H.have_uptime = 1;
        H.last_uptime = h.uptime_ms;
        if (H.ended && index >= H.end_boundary) {
            FUZZ_CHECK(h.state == MARV_PROTO_STATE_STOPPED, "heartbeat state %u after the end",
                       (unsigned)h.state);
        }
        counter = h.counter;
    }
    FUZZ_CHECK(again.id == f->id && again.len == f->len &&
                   memcmp(again.data, f->data, sizeof f->data) == 0,
               "frame 0x%03X does not pack back to the same bytes (stray bits)", (unsigned)f->id);
    if (H.ended && index >= H.end_boundary) {
        FUZZ_CHECK(kind == 3, "frame 0x%03X queued after the end", (unsigned)f->id);
    }
    if (H.have_counter[kind] && H.prev.outbox_dropped == 0u) {
        FUZZ_CHECK(counter == marv_proto_counter_next(H.last_counter[kind]),
                   "frame 0x%03X: alive counter %u after %u", (unsigned)f->id, (unsigned)counter,
                   (unsigned)H.last_counter[kind]);
    }
    H.have_counter[kind] = 1;
    H.last_counter[kind] = counter;
}

/* The outputs of the step that just ran. */
static void check_step(uint64_t cmd_index)
{
    const marv_controller_outputs *o = marv_node_last_outputs(&H.node);
    const marv_supervisor_params *sp = &H.cfg.ctrl.sup;
    const float tol = 1e-4f;
    FUZZ_CHECK(o != NULL, "a step without outputs");
    FUZZ_CHECK(isfinite(o->v_left_mps) && isfinite(o->v_right_mps) && isfinite(o->u0_cmd) &&
                   isfinite(o->w0_cmd),
               "step %u: non-finite command %g %g (u0 %g, w0 %g)", H.prev.steps,
               (double)o->v_left_mps, (double)o->v_right_mps, (double)o->u0_cmd,
               (double)o->w0_cmd);
    FUZZ_CHECK(o->mode >= MARV_MODE_IDLE && o->mode <= MARV_MODE_FAULT, "mode %d", (int)o->mode);
    H.modes_seen |= 1u << (unsigned)o->mode;
    H.faults_seen |= o->faults;
    FUZZ_CHECK(o->enable == (o->mode == MARV_MODE_FOLLOWING || o->mode == MARV_MODE_STOPPING),
               "step %u: enable %d in mode %d", H.prev.steps, o->enable, (int)o->mode);
    if (o->mode != MARV_MODE_FOLLOWING) {
        FUZZ_CHECK(o->v_left_mps == 0.0f && o->v_right_mps == 0.0f,
                   "step %u: wheel command %g/%g m/s in mode %d", H.prev.steps,
                   (double)o->v_left_mps, (double)o->v_right_mps, (int)o->mode);
    } else {
        const float umax = sp->saturation == MARV_SAT_OFF ? sp->u_plausible_mps : sp->u_max_mps;
        const float wmax = sp->saturation == MARV_SAT_OFF ? sp->w_plausible_rps : sp->w_max_rps;
        const float half = 0.5f * H.cfg.ctrl.chain.track_m;
        const float vmax = fabsf(o->u0_cmd) + fabsf(o->w0_cmd) * half;
        FUZZ_CHECK(fabsf(o->u0_cmd) <= umax * (1.0f + tol),
                   "step %u: |u0| %g m/s beyond the limit %g", H.prev.steps, (double)o->u0_cmd,
                   (double)umax);
        FUZZ_CHECK(fabsf(o->w0_cmd) <= wmax * (1.0f + tol),
                   "step %u: |w0| %g rad/s beyond the limit %g", H.prev.steps, (double)o->w0_cmd,
                   (double)wmax);
        FUZZ_CHECK(fabsf(o->v_left_mps) <= vmax * (1.0f + tol) + 1e-6f &&
                       fabsf(o->v_right_mps) <= vmax * (1.0f + tol) + 1e-6f,
                   "step %u: wheels %g/%g m/s for u0 %g, w0 %g", H.prev.steps,
                   (double)o->v_left_mps, (double)o->v_right_mps, (double)o->u0_cmd,
                   (double)o->w0_cmd);
    }
    if (H.latched) {
        FUZZ_CHECK(o->mode != MARV_MODE_FOLLOWING, "step %u: FOLLOWING after the STOP latch",
                   H.prev.steps);
    }
    /* the command the node packs for it (marv_round_sat_i32 of mm/s; |v| < 32 m/s here) */
    H.expect_cmd = 1;
    H.expect_index = cmd_index;
    H.expect_left = (int32_t)lroundf(o->v_left_mps * 1000.0f);
    H.expect_right = (int32_t)lroundf(o->v_right_mps * 1000.0f);
    H.expect_enable = (uint8_t)(o->enable ? 1u : 0u);
}

static void poll_at(uint64_t now)
{
    marv_can_frame out[16];
    uint64_t next = 0u;
    const uint32_t steps_before = H.prev.steps;
    const marv_node_state state_before = H.prev.state;
    /* a step queues its WHEEL_CMD first, behind what is already queued */
    const uint64_t cmd_index = H.emerged + H.node.out_n;
    int k, i;
    H.poll_now = now;
    k = marv_node_poll(&H.node, now, out, H.max_out, &next);
    FUZZ_CHECK(k >= 0 && (size_t)k <= H.max_out, "poll returned %d (max %u)", k,
               (unsigned)H.max_out);
    FUZZ_CHECK(next >= now, "next_us %llu before now %llu", (unsigned long long)next,
               (unsigned long long)now);
    check_status("poll");
    FUZZ_CHECK(H.prev.steps <= steps_before + 1u, "%u steps in one poll",
               H.prev.steps - steps_before);
    if (H.prev.steps > steps_before) {
        check_step(cmd_index);
    }
    if (H.prev.state == MARV_NODE_ENDED && state_before != MARV_NODE_ENDED) {
        /* frames queued from now on: heartbeats only */
        H.ended = 1;
        H.end_boundary = H.emerged + (uint64_t)k + H.node.out_n;
    }
    for (i = 0; i < k; ++i) {
        check_out_frame(&out[i]);
    }
    if (H.node.out_n > 0u) {
        FUZZ_CHECK(next == now, "frames left queued, next_us %llu not now %llu",
                   (unsigned long long)next, (unsigned long long)now);
    }
    if (marv_node_finished(&H.node)) {
        FUZZ_CHECK(H.prev.outbox_dropped > 0u || H.disabled_zero_cmds >= H.cfg.stop_frames,
                   "finished after %u of %u end frames", H.disabled_zero_cmds,
                   (unsigned)H.cfg.stop_frames);
    }
    H.next_us = next;
}

/* The target's loop up to time t: poll at every time the node asked for. */
static void poll_until(uint64_t t)
{
    int n = 0;
    while (H.next_us <= t && n < POLLS_PER_RECORD && H.budget > 0) {
        poll_at(H.next_us > H.poll_now ? H.next_us : H.poll_now);
        ++n;
        --H.budget;
    }
}

static void setup(uint8_t flags, uint8_t max_steps)
{
    marv_node_config *c = &H.cfg;
    int rc;
    memset(&H, 0, sizeof H);
    FUZZ_CHECK(marv_node_default_config(c) == MARV_OK, "default config");
    if (flags & FN_CFG_PERIOD_50) {
        c->ctrl.period_ms = 50u;
        c->ctrl.sup.period_ms = 50u;
        c->ctrl.dyn.dt = 0.05f;
        FUZZ_CHECK(marv_node_fit_sync(c) == MARV_OK, "fit_sync");
    }
    if (flags & FN_CFG_FREE_RUNNING) {
        c->sync_window_us = 0u;
    }
    c->rx_sample_times = (uint8_t)((flags & FN_CFG_RX_STAMPS) ? 1u : 0u);
    if (flags & FN_CFG_LAW_BEST) {
        c->ctrl.law = MARV_LAW_BEST;
    }
    if (flags & FN_CFG_SAT_OFF) {
        c->ctrl.sup.saturation = MARV_SAT_OFF;
    }
    if (flags & FN_CFG_STOP_FRAMES) {
        c->stop_frames = MARV_NODE_MAX_STOP_FRAMES;
    }
    if (flags & FN_CFG_NO_DYNAMIC) {
        c->ctrl.use_dynamic = 0;
    }
    c->max_steps = max_steps;
    H.boot_us = (flags & FN_CFG_LATE_ORIGIN) ? 1000000000000ull : 0u;
    rc = marv_node_init(&H.node, c, H.boot_us);
    FUZZ_CHECK(rc == MARV_OK, "init with the harness's configuration 0x%02X: %d", flags, rc);
    H.t = H.poll_now = H.next_us = H.boot_us;
    H.max_out = 16u;
    H.budget = POLL_BUDGET;
    H.prev = *marv_node_get_status(&H.node);
    check_status("init");
}

static void frame_in(const uint8_t *r)
{
    marv_can_frame f;
    const uint8_t ctl = r[2];
    const uint16_t dt = (uint16_t)(r[11] | (r[12] << 8));
    const int was_latched = H.prev.stop_latched;
    uint32_t ignored_before;
    int rc;
    const uint32_t idw = (uint32_t)(r[0] | (r[1] << 8));
    uint64_t rx;
    memset(&f, 0, sizeof f);
    f.id = idw & 0x7FFu;
    f.len = (uint8_t)((ctl & FN_CTL_DLC_MASK) > 8u ? 8u : (ctl & FN_CTL_DLC_MASK));
    memcpy(f.data, r + 3, 8u);
    if (ctl & FN_CTL_FIX_CRC) {
        f.data[7] = marv_proto_frame_crc(f.id, f.data);
    }
    H.t += delta_us(dt);
    poll_until(H.t);
    H.max_out = (ctl & FN_CTL_SMALL_OUT) ? 1u : 16u;
    ignored_before = H.prev.ignored;
    rx = H.t;
    if (idw & 0x8000u) {
        const uint64_t early = (uint64_t)((idw >> 11) & 0x0Fu) * 5000u;
        rx = H.t - (early < H.t - H.boot_us ? early : H.t - H.boot_us);
    }
    rc = marv_node_on_frame(&H.node, &f, rx);
    switch (rc) {
    case MARV_OK:
    case MARV_PROTO_E_LEN:
    case MARV_PROTO_E_CRC:
    case MARV_PROTO_E_REPEATED:
    case MARV_PROTO_E_STALE:
    case MARV_PROTO_E_JUMP:
    case MARV_NODE_E_HITCH_INVALID:
        FUZZ_CHECK(f.id == MARV_PROTO_ID_WHEEL_ODOM || f.id == MARV_PROTO_ID_HITCH ||
                       f.id == MARV_PROTO_ID_STOP,
                   "on_frame 0x%03X: %d for a frame it should ignore", (unsigned)f.id, rc);
        break;
    case MARV_NODE_IGNORED:
        break;
    default:
        FUZZ_CHECK(0, "on_frame 0x%03X returned %d", (unsigned)f.id, rc);
    }
    check_status("on_frame");
    FUZZ_CHECK((rc == MARV_NODE_IGNORED) == (H.prev.ignored == ignored_before + 1u),
               "on_frame %d, ignored %u -> %u", rc, ignored_before, H.prev.ignored);
    if (f.id == MARV_PROTO_ID_STOP && rc == MARV_OK && f.data[0] != 0u) {
        FUZZ_CHECK(H.prev.stop_latched, "a STOP frame did not latch");
    }
    if (H.prev.stop_latched && !was_latched) {
        H.latched = 1;
        H.latch_boundary = H.emerged + H.node.out_n;
    }
    if (ctl & FN_CTL_SHUTDOWN) {
        marv_node_shutdown(&H.node);
        H.shutdown = 1;
    }
    if (!(ctl & FN_CTL_BURST)) {
        poll_at(H.t);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    size_t off;
    int i;
    if (size < FN_HEADER) {
        return 0;
    }
    setup(data[0], data[1]);
    for (off = FN_HEADER; off + FN_REC <= size; off += FN_REC) {
        frame_in(data + off);
    }
    /* two more seconds of the loop, then the end */
    H.budget = POLLS_PER_RECORD;
    poll_until(H.t + 2000000u);
    H.t = H.poll_now;
    H.max_out = 16u;
    marv_node_shutdown(&H.node);
    for (i = 0; i < 2 && !marv_node_finished(&H.node); ++i) {
        poll_at(H.poll_now);
    }
    FUZZ_CHECK(marv_node_finished(&H.node), "not finished two polls after the shutdown "
               "(state %d, %u frames queued)", (int)H.prev.state, (unsigned)H.node.out_n);
#ifdef FUZZ_NODE_TRACE /* what an input did (to check the seeds): -DFUZZ_NODE_TRACE */
    printf("  steps %u, modes seen 0x%02X, faults 0x%X, stop %u/%u, sync timeouts %u, "
           "skipped %u, hitch invalid %u, drive timeouts %u, ignored %u, odom accepted %u, "
           "hitch accepted %u, startup timeout %u, phase %d us\n",
           H.prev.steps, H.modes_seen, H.faults_seen, (unsigned)H.prev.stop_latched,
           (unsigned)H.prev.stop_source, H.prev.sync_timeouts, H.prev.skipped_periods,
           H.prev.hitch_invalid, H.prev.drive_timeouts, H.prev.ignored, H.prev_rx[0].accepted,
           H.prev_rx[1].accepted, (unsigned)H.prev.startup_timeout, (int)H.prev.phase_us);
#endif
    return 0;
}
