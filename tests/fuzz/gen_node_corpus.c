/* The seed corpus of fuzz_node (tests/fuzz/corpus/node): bus recordings in the input format of
 * fuzz_node.h, written by a scripted drive and hitch encoder: WHEEL_ODOM every 20 ms (received
 * 500 us after its sample), HITCH 200 us after it, frames packed with the protocol's packers.
 * The drive is closed-loop: a node like the harness's runs alongside, the wheel ticks follow
 * the WHEEL_CMD it sends and the hitch angles follow the chain's kinematics for those wheel
 * speeds (the core's marv_chain_vel_forward, 1-ms Euler steps), so the controller sees
 * consistent motion (its supervisor checks that the hitches move as the wheels say). Each seed adds one situation: a STOP, a drive estop or fault, invalid hitches, lost,
 * repeated and corrupt frames, a silent sensor, the end by max_steps, a shutdown, other
 * configurations. Usage: fuzz_gen_node_corpus OUTDIR (the files are overwritten). */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "fuzz_node.h"
#include "marv/marv_node.h"

#define TICKS_PER_M (76600.0 / (2.0 * 3.14159265358979323846 * 0.0975))

typedef struct {
    FILE *f;
    uint8_t flags;
    marv_node node;
    uint64_t t_last, next_us;  /* the harness's clock: the sum of the encoded deltas */
    uint64_t t_wheels;         /* the wheels turned up to here */
    double v_left, v_right;    /* the drive's set-points, m/s */
    double left, right;        /* wheel travel in ticks */
    marv_chain_params chain;   /* the node's chain: the hitch angles' kinematics */
    double gamma[MARV_MAX_TRAILERS + 1];
    uint8_t c_odom, c_hitch;
    uint8_t ctl_extra;         /* FN_CTL_* flags added to every record */
} gen;

/* Encodes t - t_last in the record's units (rounded down), returns the encoding; t_last moves
 * by what the harness will decode. */
static uint16_t encode_dt(gen *g, uint64_t t)
{
    const uint64_t d = t > g->t_last ? t - g->t_last : 0u;
    uint16_t v;
    uint64_t back;
    if (d < 0x4000u) {
        v = (uint16_t)FN_DT_US(d);
        back = d;
    } else if (d / 100u < 0x4000u) {
        v = (uint16_t)FN_DT_100US(d / 100u);
        back = d / 100u * 100u;
    } else if (d / 10000u < 0x4000u) {
        v = (uint16_t)FN_DT_10MS(d / 10000u);
        back = d / 10000u * 10000u;
    } else {
        v = (uint16_t)FN_DT_S(d / 1000000u);
        back = d / 1000000u * 1000000u;
    }
    g->t_last += back;
    return v;
}

static void node_poll(gen *g, uint64_t now)
{
    marv_can_frame out[16];
    int k, i;
    k = marv_node_poll(&g->node, now, out, 16u, &g->next_us);
    for (i = 0; i < k; ++i) {
        marv_msg_wheel_cmd c;
        if (marv_proto_unpack_wheel_cmd(&out[i], &c) == MARV_OK) {
            g->v_left = c.enable ? c.left_mm_s / 1000.0 : 0.0;
            g->v_right = c.enable ? c.right_mm_s / 1000.0 : 0.0;
        }
    }
}

/* The wheels turn and the hitches follow, for dt_us at the current set-points. */
static void move(gen *g, uint64_t dt_us)
{
    while (dt_us > 0u) {
        const uint64_t step = dt_us < 1000u ? dt_us : 1000u;
        const double dt = (double)step * 1e-6;
        marv_real u0 = 0.0f, w0 = 0.0f, gam[MARV_MAX_TRAILERS + 1];
        marv_chain_vel vel;
        int i;
        g->left += g->v_left * dt * TICKS_PER_M;
        g->right += g->v_right * dt * TICKS_PER_M;
        for (i = 0; i <= MARV_MAX_TRAILERS; ++i) {
            gam[i] = (marv_real)g->gamma[i];
        }
        if (marv_chain_diff_from_wheels(&g->chain, (marv_real)g->v_left, (marv_real)g->v_right,
                                        &u0, &w0) == MARV_OK &&
            marv_chain_vel_forward(&g->chain, gam, u0, w0, &vel) == MARV_OK) {
            for (i = 1; i <= g->chain.n_trailers; ++i) {
                g->gamma[i] += (double)(vel.w[i - 1] - vel.w[i]) * dt;
            }
        }
        dt_us -= step;
    }
}

/* Time passes to t: the node is polled when it asked, the wheels turn. */
static void advance(gen *g, uint64_t t)
{
    int guard = 0;
    while (g->next_us <= t && ++guard < 100000) {
        const uint64_t at = g->next_us > g->t_wheels ? g->next_us : g->t_wheels;
        move(g, at - g->t_wheels);
        g->t_wheels = at;
        node_poll(g, at);
    }
    if (t > g->t_wheels) {
        move(g, t - g->t_wheels);
        g->t_wheels = t;
    }
}

static void emit(gen *g, uint64_t t, const marv_can_frame *fr, uint8_t ctl)
{
    uint8_t rec[FN_REC];
    const uint16_t dt = encode_dt(g, t); /* g->t_last: the time the harness will use */
    ctl = (uint8_t)(ctl | g->ctl_extra);
    advance(g, g->t_last);
    rec[0] = (uint8_t)(fr->id & 0xFFu);
    rec[1] = (uint8_t)(fr->id >> 8);
    rec[2] = (uint8_t)((fr->len & FN_CTL_DLC_MASK) | (ctl & 0xF0u));
    memcpy(rec + 3, fr->data, 8u);
    rec[11] = (uint8_t)(dt & 0xFFu);
    rec[12] = (uint8_t)(dt >> 8);
    fwrite(rec, 1u, sizeof rec, g->f);
    (void)marv_node_on_frame(&g->node, fr, g->t_last);
    if (ctl & FN_CTL_SHUTDOWN) {
        marv_node_shutdown(&g->node);
    }
    if (!(ctl & FN_CTL_BURST)) {
        node_poll(g, g->t_wheels);
    }
}

static int begin(gen *g, const char *dir, const char *name, uint8_t flags, uint8_t max_steps)
{
    char path[512];
    marv_node_config cfg;
    uint8_t hdr[FN_HEADER];
    memset(g, 0, sizeof *g);
    snprintf(path, sizeof path, "%s/%s", dir, name);
    g->f = fopen(path, "wb");
    if (g->f == NULL) {
        perror(path);
        return -1;
    }
    hdr[0] = flags;
    hdr[1] = max_steps;
    fwrite(hdr, 1u, sizeof hdr, g->f);
    g->flags = flags;
    /* the harness's configuration (fuzz_node.c setup()) */
    (void)marv_node_default_config(&cfg);
    if (flags & FN_CFG_PERIOD_50) {
        cfg.ctrl.period_ms = 50u;
        cfg.ctrl.sup.period_ms = 50u;
        cfg.ctrl.dyn.dt = 0.05f;
        (void)marv_node_fit_sync(&cfg);
    }
    if (flags & FN_CFG_FREE_RUNNING) {
        cfg.sync_window_us = 0u;
    }
    cfg.rx_sample_times = (uint8_t)((flags & FN_CFG_RX_STAMPS) ? 1u : 0u);
    if (flags & FN_CFG_LAW_BEST) {
        cfg.ctrl.law = MARV_LAW_BEST;
    }
    if (flags & FN_CFG_SAT_OFF) {
        cfg.ctrl.sup.saturation = MARV_SAT_OFF;
    }
    if (flags & FN_CFG_STOP_FRAMES) {
        cfg.stop_frames = MARV_NODE_MAX_STOP_FRAMES;
    }
    if (flags & FN_CFG_NO_DYNAMIC) {
        cfg.ctrl.use_dynamic = 0;
    }
    cfg.max_steps = max_steps;
    g->chain = cfg.ctrl.chain;
    g->t_last = (flags & FN_CFG_LATE_ORIGIN) ? 1000000000000ull : 0u;
    if (marv_node_init(&g->node, &cfg, g->t_last) != MARV_OK) {
        fprintf(stderr, "%s: node init failed\n", name);
        fclose(g->f);
        return -1;
    }
    g->next_us = g->t_wheels = g->t_last;
    return 0;
}

static int end(gen *g) { return fclose(g->f) == 0 ? 0 : -1; }

typedef struct {
    uint8_t estop, drive_fault, cmd_timeout;
    uint8_t hitch_valid; /* 0: the right bits (0x3) */
} extras;

static marv_can_frame odom(gen *g, const extras *x)
{
    marv_msg_wheel_odom m;
    marv_can_frame f;
    memset(&m, 0, sizeof m);
    m.left_ticks = (uint32_t)(int64_t)llround(g->left) & MARV_PROTO_TICKS_MASK;
    m.right_ticks = (uint32_t)(int64_t)llround(g->right) & MARV_PROTO_TICKS_MASK;
    m.drive_enabled = 1u;
    if (x != NULL) {
        m.estop = x->estop;
        m.drive_fault = x->drive_fault;
        m.cmd_timeout = x->cmd_timeout;
    }
    m.counter = g->c_odom;
    g->c_odom = marv_proto_counter_next(g->c_odom);
    (void)marv_proto_pack_wheel_odom(&m, &f);
    return f;
}

static marv_can_frame hitch(gen *g, const extras *x)
{
    marv_msg_hitch m;
    marv_can_frame f;
    int i;
    memset(&m, 0, sizeof m);
    for (i = 1; i <= g->chain.n_trailers && i <= (int)MARV_PROTO_HITCH_MAX; ++i) {
        /* the encoder: count = gamma / (2 pi) * 4096 modulo 4096 (zero 0, sign +1) */
        const long c = lround(g->gamma[i] / (2.0 * 3.14159265358979323846) * 4096.0);
        m.count[i - 1] = (uint32_t)(((c % 4096) + 4096) % 4096);
    }
    m.valid = (x != NULL && x->hitch_valid) ? x->hitch_valid : 0x3u;
    m.counter = g->c_hitch;
    g->c_hitch = marv_proto_counter_next(g->c_hitch);
    (void)marv_proto_pack_hitch(&m, &f);
    return f;
}

/* Sensor periods i0..i1-1 (20 ms each from the node's origin), both sensors. */
static void sensors(gen *g, uint64_t t0, int i0, int i1, const extras *x)
{
    int i;
    for (i = i0; i < i1; ++i) {
        const uint64_t ts = t0 + (uint64_t)i * 20000u;
        marv_can_frame o, h;
        advance(g, ts + 500u); /* the ticks at the sample (plus the delay: small) */
        o = odom(g, x);
        emit(g, ts + 500u, &o, 0u);
        h = hitch(g, x);
        emit(g, ts + 700u, &h, 0u);
    }
}

static marv_can_frame stop_frame(uint8_t request, uint8_t len)
{
    marv_can_frame f;
    memset(&f, 0, sizeof f);
    f.id = MARV_PROTO_ID_STOP;
    f.len = len;
    f.data[0] = request;
    return f;
}

int main(int argc, char **argv)
{
    const char *dir;
    gen g;
    uint64_t t0;
    int bad = 0;
    if (argc != 2) {
        fprintf(stderr, "usage: %s OUTDIR\n", argv[0]);
        return 2;
    }
    dir = argv[1];

    /* 4 s of nominal reversing */
    if (begin(&g, dir, "nominal_4s", 0u, 0u) == 0) {
        sensors(&g, g.t_last, 0, 200, NULL);
        bad |= end(&g);
    } else {
        bad = 1;
    }
    /* free-running schedule */
    if (begin(&g, dir, "free_running", FN_CFG_FREE_RUNNING, 0u) == 0) {
        sensors(&g, g.t_last, 0, 100, NULL);
        bad |= end(&g);
    }
    /* a STOP frame at 1.5 s (DLC 1, as `cansend vcan0 010#01`) */
    if (begin(&g, dir, "stop_frame", 0u, 0u) == 0) {
        marv_can_frame s;
        t0 = g.t_last;
        sensors(&g, t0, 0, 75, NULL);
        s = stop_frame(1u, 1u);
        emit(&g, t0 + 1510000u, &s, 0u);
        sensors(&g, t0, 76, 150, NULL);
        bad |= end(&g);
    }
    /* the drive reports its latched emergency stop; then a drive fault */
    if (begin(&g, dir, "drive_estop_fault", 0u, 0u) == 0) {
        extras x;
        t0 = g.t_last;
        memset(&x, 0, sizeof x);
        sensors(&g, t0, 0, 60, NULL);
        x.estop = 1u;
        sensors(&g, t0, 60, 70, &x);
        x.estop = 0u;
        x.drive_fault = 1u;
        sensors(&g, t0, 70, 90, &x);
        bad |= end(&g);
    }
    /* the drive's command timeout while running */
    if (begin(&g, dir, "drive_cmd_timeout", 0u, 0u) == 0) {
        extras x;
        t0 = g.t_last;
        memset(&x, 0, sizeof x);
        sensors(&g, t0, 0, 50, NULL);
        x.cmd_timeout = 1u;
        sensors(&g, t0, 50, 60, &x);
        sensors(&g, t0, 60, 80, NULL);
        bad |= end(&g);
    }
    /* HITCH frames without the second hitch's valid bit: stale hitches, FAULT */
    if (begin(&g, dir, "hitch_invalid", 0u, 0u) == 0) {
        extras x;
        t0 = g.t_last;
        memset(&x, 0, sizeof x);
        sensors(&g, t0, 0, 50, NULL);
        x.hitch_valid = 0x1u;
        sensors(&g, t0, 50, 100, &x);
        bad |= end(&g);
    }
    /* lost frames, a repeated frame, a stale (old) one, a jump beyond max_delta, resync */
    if (begin(&g, dir, "lost_repeated_stale", 0u, 0u) == 0) {
        marv_can_frame o, h, old;
        t0 = g.t_last;
        sensors(&g, t0, 0, 40, NULL);
        old = odom(&g, NULL);                        /* counter c */
        emit(&g, t0 + 40u * 20000u + 500u, &old, 0u);
        emit(&g, t0 + 40u * 20000u + 600u, &old, 0u); /* repeated */
        g.c_odom = marv_proto_counter_next(marv_proto_counter_next(g.c_odom)); /* 2 lost */
        sensors(&g, t0, 41, 50, NULL);
        emit(&g, t0 + 50u * 20000u + 100u, &old, 0u); /* stale */
        g.c_odom = (uint8_t)((g.c_odom + 6u) & 0x0Fu); /* a jump of 7 > max_delta */
        g.c_hitch = (uint8_t)((g.c_hitch + 9u) & 0x0Fu);
        o = odom(&g, NULL);
        emit(&g, t0 + 50u * 20000u + 500u, &o, 0u);
        h = hitch(&g, NULL);
        emit(&g, t0 + 50u * 20000u + 700u, &h, 0u);
        sensors(&g, t0, 51, 100, NULL);
        bad |= end(&g);
    }
    /* corrupt and foreign frames among good ones */
    if (begin(&g, dir, "bad_frames", 0u, 0u) == 0) {
        marv_can_frame f;
        marv_msg_heartbeat hb;
        t0 = g.t_last;
        sensors(&g, t0, 0, 30, NULL);
        f = odom(&g, NULL);
        f.data[2] ^= 0x10u; /* CRC mismatch */
        emit(&g, t0 + 600000u + 100u, &f, 0u);
        f = hitch(&g, NULL);
        f.len = 7u; /* wrong DLC */
        emit(&g, t0 + 600000u + 200u, &f, 0u);
        memset(&hb, 0, sizeof hb);
        hb.node_id = MARV_PROTO_NODE_DRIVE;
        hb.state = MARV_PROTO_STATE_OPERATIONAL;
        hb.uptime_ms = 12345u;
        (void)marv_proto_pack_heartbeat(&hb, &f);
        emit(&g, t0 + 600000u + 300u, &f, 0u);
        f = stop_frame(0u, 1u); /* STOP with request 0: no stop */
        emit(&g, t0 + 600000u + 400u, &f, 0u);
        f = stop_frame(1u, 0u); /* STOP without data: rejected */
        emit(&g, t0 + 600000u + 450u, &f, 0u);
        sensors(&g, t0, 31, 80, NULL);
        bad |= end(&g);
    }
    /* the drive goes silent at 1.6 s, the hitches go on: stale wheels */
    if (begin(&g, dir, "odom_silent", 0u, 0u) == 0) {
        int i;
        t0 = g.t_last;
        sensors(&g, t0, 0, 80, NULL);
        for (i = 80; i < 130; ++i) {
            marv_can_frame h = hitch(&g, NULL);
            emit(&g, t0 + (uint64_t)i * 20000u + 700u, &h, 0u);
        }
        bad |= end(&g);
    }
    /* the end after 10 steps */
    if (begin(&g, dir, "max_steps_10", 0u, 10u) == 0) {
        sensors(&g, g.t_last, 0, 70, NULL);
        bad |= end(&g);
    }
    /* a shutdown (a signal, a button) at 1 s */
    if (begin(&g, dir, "shutdown", FN_CFG_STOP_FRAMES, 0u) == 0) {
        marv_can_frame o;
        t0 = g.t_last;
        sensors(&g, t0, 0, 50, NULL);
        advance(&g, t0 + 50u * 20000u + 500u);
        o = odom(&g, NULL);
        emit(&g, t0 + 50u * 20000u + 500u, &o, FN_CTL_SHUTDOWN);
        sensors(&g, t0, 51, 60, NULL);
        bad |= end(&g);
    }
    /* the method best */
    if (begin(&g, dir, "law_best", FN_CFG_LAW_BEST, 0u) == 0) {
        sensors(&g, g.t_last, 0, 150, NULL);
        bad |= end(&g);
    }
    /* 50-ms period, receive-time stamps */
    if (begin(&g, dir, "period_50ms_rx_stamps", FN_CFG_PERIOD_50 | FN_CFG_RX_STAMPS, 0u) == 0) {
        sensors(&g, g.t_last, 0, 100, NULL);
        bad |= end(&g);
    }
    /* a late clock origin, saturation off, no compensator, one frame out per poll */
    if (begin(&g, dir, "late_origin_sat_off_small_out",
              FN_CFG_LATE_ORIGIN | FN_CFG_SAT_OFF | FN_CFG_NO_DYNAMIC, 0u) == 0) {
        g.ctl_extra = FN_CTL_SMALL_OUT;
        sensors(&g, g.t_last, 0, 100, NULL);
        bad |= end(&g);
    }
    /* no sensor at all for 12 s (startup timeout), then a pair and nothing (lock timeout),
     * then the sensors in bursts of five periods (frames queued in a serial line) */
    if (begin(&g, dir, "startup_lock_bursts", 0u, 0u) == 0) {
        marv_msg_heartbeat hb;
        marv_can_frame f;
        int i, j;
        t0 = g.t_last;
        memset(&hb, 0, sizeof hb);
        hb.node_id = MARV_PROTO_NODE_HITCH;
        (void)marv_proto_pack_heartbeat(&hb, &f);
        emit(&g, t0 + 12000000u, &f, 0u);
        f = odom(&g, NULL);
        emit(&g, t0 + 12000500u, &f, 0u);
        f = hitch(&g, NULL);
        emit(&g, t0 + 12000700u, &f, 0u);
        t0 += 12500000u;
        for (i = 0; i < 20; ++i) {
            for (j = 0; j < 5; ++j) {
                const uint64_t t = t0 + (uint64_t)(5 * i + 4) * 20000u + (uint64_t)j * 150u;
                advance(&g, t);
                f = odom(&g, NULL);
                emit(&g, t, &f, FN_CTL_BURST);
                f = hitch(&g, NULL);
                emit(&g, t + 50u, &f, j == 4 ? 0u : FN_CTL_BURST);
            }
        }
        bad |= end(&g);
    }
    /* a long gap (an overrun: more periods than the harness polls in a record) */
    if (begin(&g, dir, "overrun_gap", 0u, 0u) == 0) {
        t0 = g.t_last;
        sensors(&g, t0, 0, 50, NULL);
        sensors(&g, t0 + 9000000u, 50, 80, NULL);
        bad |= end(&g);
    }
    return bad ? 1 : 0;
}
