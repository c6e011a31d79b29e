/* marv_sim live: the plant in real time on a CAN bus, published over LCM.
 *
 * The simulator plays the robot: its motor drive (reads WHEEL_CMD, stops the wheels when no
 * valid command arrived for 300 ms or after a STOP frame, sends WHEEL_ODOM with 24-bit
 * cumulative encoder ticks) and its hitch encoders (HITCH, raw 12-bit counts), both at 50 Hz.
 * The plant is stepped every 5 ms on an absolute-time schedule (RK4 at the scenario's step).
 * LCM: MARV_RUN_INFO (once, and every second), MARV_STATE at 50 Hz, MARV_WHEEL_CMD for every
 * accepted command, MARV_CTRL_STATUS from the controller's status frames, MARV_CAN for every
 * frame seen on the bus (rx) and sent (tx).
 *
 * Injected faults (marv_sim_scenario.faults, docs/faults.md): the sensor frames go to the bus
 * through a faulty link (loss, bursts, delay, jitter, duplicates, bit flips, reordering), the
 * received WHEEL_CMD frames reach the drive through another, senders fall silent, STOP frames
 * are sent, hitch readings are altered or reported invalid. A pty whose controller went away
 * is watched for the next one (a restarted controller opens the same line again).
 */
#define _GNU_SOURCE
#include "marv_sim/live.h"

#include <errno.h>
#include <fcntl.h>
#include <lcm/lcm.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "marv/marv_math.h"
#include "marv/marv_protocol.h"
#include "marv_can_frame_t.h"
#include "marv_channels.h"
#include "marv_ctrl_status_t.h"
#include "marv_linux/can_transport.h"
#include "marv_run_info_t.h"
#include "marv_state_t.h"
#include "marv_wheel_cmd_t.h"

static volatile sig_atomic_t g_stop = 0;

static void on_signal(int sig)
{
    (void)sig;
    g_stop = 1;
}

/* CLOCK_MONOTONIC in us: the clock of the transport's receive deadlines */
static int64_t mono_us(void) { return marv_can_mono_us(); }

static int64_t wall_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

typedef struct {
    lcm_t *lcm;
    marv_can_transport *bus;
    int64_t t0_wall_us;
    uint64_t can_tx_errors;
    int closed;
    double u_drive, w_drive; /* what the drive applies to the plant now */
} live_io;

static void publish_can(live_io *io, const marv_can_frame *f, int rx, int64_t utime)
{
    marv_can_frame_t m;
    int i;
    m.utime = utime;
    m.id = (int32_t)f->id;
    m.len = (int8_t)f->len;
    for (i = 0; i < 8; ++i) {
        m.data[i] = (int8_t)f->data[i];
    }
    m.rx = rx ? 1 : 0;
    marv_can_frame_t_publish(io->lcm, MARV_CHANNEL_CAN, &m);
}

static void bus_send(live_io *io, const marv_can_frame *f)
{
    if (io->closed) {
        return;
    }
    if (marv_can_send(io->bus, f) != 0) {
        io->can_tx_errors++;
    }
    publish_can(io, f, 0, wall_us());
}

/* Sensor frames held back during an injected stall (see marv_sim_live_options). */
#define HELD_MAX 64
typedef struct {
    marv_can_frame f[HELD_MAX];
    int n;
    uint32_t stalls, held_total;
} held_frames;

/* What the injected faults did, and what the controller and the drive did about them, for
 * --stats (docs/faults.md). Times in seconds of the run's clock (from the first command);
 * -1: never. */
#define DRIVE_STOPS_MAX 8
typedef struct {
    marv_sim_link sensor, cmd;      /* sensor frames to the bus, commands to the drive */
    uint32_t silenced;              /* sensor frames a silent sender did not send */
    uint32_t stops_sent;
    double stop_sent_s;
    double last_odom_s;             /* the last WHEEL_ODOM that went on the bus */
    double first_fault_s;           /* the first CTRL_STATUS1 with Mode FAULT ... */
    uint32_t first_fault_bits;      /* ... and its Fault bits */
    double first_stopping_s;        /* the first in STOPPING or DONE */
    double first_disabled_cmd_s;    /* the first accepted WHEEL_CMD with Enable 0 */
    uint32_t enabled_after_fault;   /* accepted enabling commands after the first FAULT */
    int last_mode;
    uint32_t last_faults;
    int n_stops;                    /* the drive's watchdog stops: the last command, the stop */
    double stop_last_cmd_s[DRIVE_STOPS_MAX], stop_s[DRIVE_STOPS_MAX];
    int line_closed_n, reopened_n;
    double closed_s, reopen_s;
    uint32_t cmds_after_reopen, enabled_after_reopen;
    int mode_after_reopen;          /* Mode of the first status after the last reopening */
    uint32_t faults_after_reopen;
    double max_u_after_reopen;      /* max |u| the drive applied after it */
} fault_report;

static void sensor_send(held_frames *h, int stalled, const marv_can_frame *f,
                        fault_report *fr, int64_t now_us, double t_s)
{
    if (stalled && h->n < HELD_MAX) {
        h->f[h->n++] = *f;
        h->held_total++;
        return;
    }
    marv_sim_link_push(&fr->sensor, f, now_us, t_s);
}

static void sensor_flush(held_frames *h, fault_report *fr, int64_t now_us, double t_s)
{
    int i;
    for (i = 0; i < h->n; ++i) {
        marv_sim_link_push(&fr->sensor, &h->f[i], now_us, t_s);
    }
    if (h->n > 0) {
        h->stalls++;
    }
    h->n = 0;
}

/* The sensor frames whose time has come go on the bus. */
static void sensor_release(live_io *io, fault_report *fr, int64_t now_us, double t_s)
{
    marv_can_frame f;
    while (marv_sim_link_pop(&fr->sensor, now_us, &f)) {
        bus_send(io, &f);
        if (f.id == MARV_PROTO_ID_WHEEL_ODOM && t_s >= 0.0) {
            fr->last_odom_s = t_s;
        }
    }
}

/* The drive: its command checker and watchdog, what it applies, and its status bits.
 * DriveEnabled: following enabling commands now. CmdTimeout: it was following enabling
 * commands and they stopped coming, so it stopped the wheels on its own; latched until the
 * next enabling command (a deliberate end, disabled commands, leaves it clear). EStop: a STOP
 * frame, latched for the run (an operator resets a real drive). */
typedef struct {
    marv_proto_checker chk;
    marv_cmd_watchdog wd;
    double u_ref, w_ref;
    int last_enable, timed_out, estop, started;
    uint32_t accepted;
    double last_cmd_s;
} drive_state;

static void drive_cmd(live_io *io, drive_state *d, fault_report *fr, const marv_can_frame *f,
                      int64_t utime, int64_t now, int64_t t0, double track)
{
    marv_msg_wheel_cmd c;
    const uint32_t now_ms = (uint32_t)((now - t0) / 1000);
    const double t_s = (double)(now - t0) * 1e-6;
    if (marv_proto_checker_check(&d->chk, f, now_ms) == MARV_OK &&
        marv_proto_unpack_wheel_cmd(f, &c) == MARV_OK) {
        const double vl = (double)c.left_mm_s * 1e-3, vr = (double)c.right_mm_s * 1e-3;
        marv_wheel_cmd_t w;
        marv_cmd_watchdog_feed(&d->wd, now_ms);
        d->u_ref = c.enable ? 0.5 * (vl + vr) : 0.0;
        d->w_ref = c.enable ? (vr - vl) / track : 0.0;
        d->last_enable = c.enable ? 1 : 0;
        if (c.enable) {
            d->timed_out = 0;
        }
        d->accepted++;
        d->last_cmd_s = t_s;
        if (!c.enable && fr->first_disabled_cmd_s < 0.0 && d->started) {
            fr->first_disabled_cmd_s = t_s;
        }
        if (c.enable && fr->first_fault_s >= 0.0) {
            fr->enabled_after_fault++;
        }
        if (fr->reopened_n > 0) {
            fr->cmds_after_reopen++;
            if (c.enable) {
                fr->enabled_after_reopen++;
            }
        }
        d->started = 1;
        w.utime = utime;
        w.t_s = t_s;
        w.left_mps = vl;
        w.right_mps = vr;
        w.enable = c.enable ? 1 : 0;
        w.counter = (int16_t)c.counter;
        marv_wheel_cmd_t_publish(io->lcm, MARV_CHANNEL_WHEEL_CMD, &w);
    }
}

/* The commands whose time has come reach the drive. */
static void cmd_release(live_io *io, drive_state *d, fault_report *fr, int64_t now, int64_t t0,
                        double track)
{
    marv_can_frame f;
    while (marv_sim_link_pop(&fr->cmd, now, &f)) {
        drive_cmd(io, d, fr, &f, wall_us(), now, t0, track);
    }
}

static void print_link(FILE *out, const char *name, const marv_sim_link_stats *s)
{
    fprintf(out,
            "\"%s\": {\"frames\": %u, \"dropped\": %u, \"burst_dropped\": %u, "
            "\"duplicated\": %u, \"corrupted\": %u, \"delayed\": %u, \"reordered\": %u, "
            "\"overflow\": %u}",
            name, s->frames, s->dropped, s->burst_dropped, s->duplicated, s->corrupted, s->delayed,
            s->reordered, s->overflow);
}

/* The "faults" object of the --stats line. */
static void print_fault_report(FILE *out, const marv_sim_fault_set *set, const fault_report *fr,
                               uint32_t hitch_invalid, uint32_t hitch_altered)
{
    char spec[MARV_SIM_FAULT_SPEC_MAX];
    int i;
    fprintf(out, "\"faults\": {\"specs\": [");
    for (i = 0; i < set->n; ++i) {
        marv_sim_fault_format(&set->f[i], spec, sizeof(spec));
        fprintf(out, "%s\"%s\"", i ? ", " : "", spec);
    }
    fprintf(out, "], \"seed\": %llu, ", (unsigned long long)set->seed);
    print_link(out, "sensor", &fr->sensor.st);
    fprintf(out, ", ");
    print_link(out, "cmd", &fr->cmd.st);
    fprintf(out,
            ", \"silenced\": %u, \"stops_sent\": %u, \"stop_sent_s\": %.4f, "
            "\"hitch_invalid_readings\": %u, \"hitch_altered_readings\": %u}, ",
            fr->silenced, fr->stops_sent, fr->stop_sent_s, hitch_invalid, hitch_altered);
    fprintf(out,
            "\"events\": {\"last_odom_s\": %.4f, \"first_fault_s\": %.4f, "
            "\"first_fault_bits\": %u, \"first_stopping_s\": %.4f, "
            "\"first_disabled_cmd_s\": %.4f, \"enabled_after_fault\": %u, "
            "\"last_mode\": %d, \"last_faults\": %u, \"drive_stops\": [",
            fr->last_odom_s, fr->first_fault_s, fr->first_fault_bits, fr->first_stopping_s,
            fr->first_disabled_cmd_s, fr->enabled_after_fault, fr->last_mode, fr->last_faults);
    for (i = 0; i < fr->n_stops; ++i) {
        fprintf(out, "%s[%.4f, %.4f]", i ? ", " : "", fr->stop_last_cmd_s[i], fr->stop_s[i]);
    }
    fprintf(out,
            "], \"line_closed\": %d, \"closed_s\": %.4f, \"reopened\": %d, "
            "\"reopen_s\": %.4f, \"cmds_after_reopen\": %u, \"enabled_after_reopen\": %u, "
            "\"mode_after_reopen\": %d, \"faults_after_reopen\": %u, "
            "\"max_u_after_reopen\": %.4f}",
            fr->line_closed_n, fr->closed_s, fr->reopened_n, fr->reopen_s, fr->cmds_after_reopen,
            fr->enabled_after_reopen, fr->mode_after_reopen, fr->faults_after_reopen,
            fr->max_u_after_reopen);
}

static void publish_state(live_io *io, const marv_sim_plant *pl, double t_run)
{
    marv_sim_plant_output o;
    marv_state_t s;
    double x[MARV_SIM_MAX_ELEMENTS], y[MARV_SIM_MAX_ELEMENTS], psi[MARV_SIM_MAX_ELEMENTS];
    double g[MARV_SIM_MAX_ELEMENTS];
    int i;
    marv_sim_plant_get_output(pl, &o);
    for (i = 0; i <= o.n_trailers; ++i) {
        x[i] = o.x[i];
        y[i] = o.y[i];
        psi[i] = o.psi[i];
    }
    for (i = 1; i <= o.n_trailers; ++i) {
        g[i - 1] = o.gamma[i];
    }
    s.utime = wall_us();
    s.t_s = t_run;
    s.n_trailers = (int8_t)o.n_trailers;
    s.n_elements = (int8_t)(o.n_trailers + 1);
    s.x = x;
    s.y = y;
    s.psi = psi;
    s.gamma = g;
    s.u0 = o.u[0];
    s.w0 = o.w[0];
    s.wheel_left_mps = o.wheel_left;
    s.wheel_right_mps = o.wheel_right;
    s.xc = o.xc;
    s.yc = o.yc;
    s.jackknife = pl->jackknifed ? 1 : 0;
    s.u_drive_mps = io->u_drive;
    s.w_drive_rps = io->w_drive;
    marv_state_t_publish(io->lcm, MARV_CHANNEL_STATE, &s);
}

static void publish_run_info(live_io *io, const marv_sim_scenario *sc, const char *json)
{
    marv_run_info_t ri;
    const marv_mission_method_info *mi = marv_mission_method_info_get(sc->mission.method);
    ri.utime = wall_us();
    ri.scenario_name = (char *)sc->mission.name;
    ri.method = (char *)(mi != NULL ? mi->name : "unknown");
    ri.scenario_json = (char *)(json != NULL ? json : "{}");
    ri.source = (char *)"live";
    marv_run_info_t_publish(io->lcm, MARV_CHANNEL_RUN_INFO, &ri);
}

void marv_sim_live_default_options(marv_sim_live_options *o)
{
    memset(o, 0, sizeof(*o));
    o->bus = NULL;
    o->pty_fd = -1;
    o->lcm_url = NULL;
    o->sensor_period_ms = 20;
    o->state_period_ms = 20;
    o->tick_ms = 5;
    o->startup_timeout_s = 10.0;
}

int marv_sim_live_run(const marv_sim_scenario *sc, const marv_sim_live_options *opt,
                      marv_sim_result *res, char *err, size_t errlen)
{
    marv_can_transport bus;
    marv_can_options co;
    live_io io;
    marv_sim_plant pl;
    marv_sim_plant_params pp;
    marv_sim_sensor_params sp;
    marv_sim_sensors sens;
    marv_sim_measurement meas;
    marv_sim_metrics met;
    marv_mission_params mp;
    marv_controller_config cfg;
    marv_proto_checker chk_st1, chk_st2;
    drive_state drv;
    marv_ctrl_status_t st;
    marv_msg_ctrl_status1 s1;
    int have_s1 = 0, rc, i, n, line_closed = 0, status_after_reopen = 0;
    uint8_t c_odom = 0, c_hitch = 0, c_hb = 0;
    double duration = sc->mission.duration_s;
    int64_t t0, t_wait0, next, next_sensor, next_state, next_info, next_hb, next_path;
    char *json = NULL;
    struct sigaction sa;
    const int64_t tick_us = (int64_t)opt->tick_ms * 1000;
    held_frames held;
    int stalled = 0;
    int64_t next_pause = 0;
    uint32_t pauses = 0;
    static fault_report fr; /* two links of 128 frames: not on the stack */
    marv_sim_hitch_faults hfaults;
    double next_stop;

    memset(&io, 0, sizeof(io));
    memset(&held, 0, sizeof(held));
    memset(&drv, 0, sizeof(drv));
    memset(&fr, 0, sizeof(fr));
    fr.stop_sent_s = fr.last_odom_s = fr.first_fault_s = fr.first_stopping_s = -1.0;
    fr.first_disabled_cmd_s = fr.closed_s = fr.reopen_s = -1.0;
    fr.last_mode = fr.mode_after_reopen = -1;
    marv_sim_link_init(&fr.sensor, &sc->faults, MARV_SIM_DIR_SENSOR);
    marv_sim_link_init(&fr.cmd, &sc->faults, MARV_SIM_DIR_CMD);
    marv_sim_hitch_faults_init(&hfaults, &sc->faults);
    next_stop = marv_sim_faults_next_stop(&sc->faults, 0.0);
    if (opt->pause_ms < 0 || opt->pause_every_ms < 0 ||
        (opt->pause_ms > 0 && opt->pause_ms >= opt->pause_every_ms)) {
        snprintf(err, errlen, "process pause: %d ms every %d ms (needs 0 < pause < every)",
                 opt->pause_ms, opt->pause_every_ms);
        return MARV_SIM_BATCH_E_CONFIG;
    }
    if (opt->stall_ms < 0 || opt->stall_every_ms < 0 ||
        (opt->stall_ms > 0 && opt->stall_ms >= opt->stall_every_ms)) {
        snprintf(err, errlen, "sensor stall: %d ms every %d ms (needs 0 < stall < every)",
                 opt->stall_ms, opt->stall_every_ms);
        return MARV_SIM_BATCH_E_CONFIG;
    }
    if (opt->stall_ms > 0 && opt->sensor_period_ms > 0 &&
        opt->stall_ms >= (HELD_MAX / 2) * opt->sensor_period_ms) {
        /* two frames per sensor period are held: a longer stall would overflow the buffer and
         * send frames out of order */
        snprintf(err, errlen, "sensor stall: %d ms is too long (at most %d ms: %d frames are "
                              "held)", opt->stall_ms,
                 (HELD_MAX / 2) * opt->sensor_period_ms - 1, HELD_MAX);
        return MARV_SIM_BATCH_E_CONFIG;
    }
    rc = marv_sim_mission_config(sc, &mp, &cfg, err, errlen); /* for the path and the metrics */
    if (rc != MARV_OK) {
        return rc;
    }
    if (marv_sim_faults_check(&sc->faults, 1, sc->mission.vehicle.n_trailers, err, errlen) != 0) {
        return MARV_SIM_BATCH_E_CONFIG;
    }
    if (opt->duration_s > 0.0) {
        duration = opt->duration_s;
    }
    if (marv_sim_scenario_plant_params(sc, &pp) != MARV_SIM_OK) {
        snprintf(err, errlen, "plant: initialisation failed");
        return MARV_SIM_BATCH_E_PLANT;
    }
    marv_sim_faults_apply_plant(&sc->faults, &pp); /* a plant that differs from the model */
    if (marv_sim_plant_init(&pl, &pp) != 0 || marv_sim_scenario_apply_initial(sc, &pl) != MARV_SIM_OK ||
        marv_sim_scenario_sensor_params(sc, &sp) != MARV_SIM_OK) {
        snprintf(err, errlen, "plant: initialisation failed");
        return MARV_SIM_BATCH_E_PLANT;
    }
    sp.mode = MARV_SIM_SENSORS_ENCODERS; /* on a bus the controller only gets encoder counts */
    marv_sim_faults_apply_sensors(&sc->faults, &sp);
    if (marv_sim_sensors_init(&sens, &sp) != MARV_SIM_OK) {
        snprintf(err, errlen, "sensors: initialisation failed");
        return MARV_SIM_BATCH_E_PLANT;
    }
    n = pl.p.n_trailers;

    marv_can_default_options(&co);
    if (opt->pty_fd >= 0 && opt->bus == NULL) {
        rc = marv_can_open_slcan_fd(&bus, opt->pty_fd, "pty", &co);
    } else {
        rc = marv_can_open(&bus, opt->bus, &co);
    }
    if (rc != 0) {
        snprintf(err, errlen, "bus %s: %s%s", opt->bus ? opt->bus : "pty", marv_can_error(&bus),
                 rc == MARV_CAN_E_NOSUPPORT
                     ? " (tools/marv run --bus uml runs the closed loop in a Linux guest that has "
                       "vcan; --bus pty uses SLCAN on a pseudo-terminal)"
                     : "");
        return MARV_SIM_LIVE_E_BUS_OPEN;
    }
    io.bus = &bus;
    io.lcm = lcm_create(opt->lcm_url);
    if (io.lcm == NULL) {
        snprintf(err, errlen, "LCM: cannot create a provider for %s",
                 opt->lcm_url ? opt->lcm_url : "$LCM_DEFAULT_URL or the default URL");
        marv_can_close(&bus);
        return MARV_SIM_LIVE_E_LCM;
    }
    if (marv_proto_checker_init_default(&drv.chk, MARV_PROTO_ID_WHEEL_CMD) != 0 ||
        marv_proto_checker_init_default(&chk_st1, MARV_PROTO_ID_CTRL_STATUS1) != 0 ||
        marv_proto_checker_init_default(&chk_st2, MARV_PROTO_ID_CTRL_STATUS2) != 0 ||
        marv_cmd_watchdog_init(&drv.wd, MARV_PROTO_CMD_TIMEOUT_MS) != 0) {
        snprintf(err, errlen, "internal: protocol checker initialisation failed");
        lcm_destroy(io.lcm);
        marv_can_close(&bus);
        return MARV_SIM_LIVE_E_BUS;
    }
    if (marv_sim_metrics_init(&met, sc, &cfg.path, &cfg.tracker, &pl, res) != MARV_OK) {
        snprintf(err, errlen, "path: tracker initialisation failed");
        lcm_destroy(io.lcm);
        marv_can_close(&bus);
        return MARV_SIM_BATCH_E_CONFIG;
    }
    met.duration_s = duration; /* the rms is over the second half of the run actually made */
    json = marv_sim_scenario_to_json(sc);
    memset(&sa, 0, sizeof(sa));
    sa.sa_handler = on_signal;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    memset(&st, 0, sizeof(st));

    t0 = mono_us();
    t_wait0 = t0; /* t0 moves with the wait for the first command; this does not */
    io.t0_wall_us = wall_us();
    next = t0;
    next_sensor = next_state = next_info = next_hb = next_path = t0;
    publish_run_info(&io, sc, json);
    next_pause = INT64_MAX; /* the pauses count from the run's start (the first command) */
    while (!g_stop) {
        int64_t now, wake;
        uint32_t now_ms;
        double t_run;
        if (opt->pause_ms > 0 && drv.started && next_pause == INT64_MAX) {
            next_pause = mono_us() + (int64_t)opt->pause_every_ms * 1000;
        }
        if (opt->pause_ms > 0 && mono_us() >= next_pause) {
            /* injected: this process is not scheduled for pause_ms */
            const int64_t until = mono_us() + (int64_t)opt->pause_ms * 1000;
            while (!g_stop && mono_us() < until) {
                const int64_t left = until - mono_us();
                struct timespec ts;
                ts.tv_sec = (time_t)(left / 1000000);
                ts.tv_nsec = (long)(left % 1000000) * 1000L;
                nanosleep(&ts, NULL);
            }
            next_pause += (int64_t)opt->pause_every_ms * 1000;
            pauses++;
        }
        now = mono_us();
        now_ms = (uint32_t)((now - t0) / 1000);
        /* the run's clock of the bus faults: they act from the first command on */
        t_run = drv.started ? (double)(now - t0) * 1e-6 : -1.0;
        /* frames held on the faulty links whose time has come */
        sensor_release(&io, &fr, now, t_run);
        cmd_release(&io, &drv, &fr, now, t0, pl.p.track);
        /* 1. the bus until the next tick (or the next frame due on a link) */
        if (now < next) {
            marv_can_msg m;
            int r;
            wake = next;
            if (marv_sim_link_next_us(&fr.sensor) < wake) {
                wake = marv_sim_link_next_us(&fr.sensor);
            }
            if (marv_sim_link_next_us(&fr.cmd) < wake) {
                wake = marv_sim_link_next_us(&fr.cmd);
            }
            if (wake <= now) {
                continue;
            }
            if (line_closed) {
                /* a hung-up pty: is there a new controller on it (a restart)? */
                r = opt->pty_fd >= 0 ? marv_can_recv_until(&bus, &m, 0) : MARV_CAN_E_CLOSED;
                if (r != MARV_CAN_E_CLOSED && r >= 0) {
                    fprintf(stderr, "marv_sim: the serial line was opened again at %.2f s\n",
                            (double)(now - t0) * 1e-6);
                    line_closed = 0;
                    io.closed = 0;
                    fr.reopened_n++;
                    fr.reopen_s = (double)(now - t0) * 1e-6;
                    fr.cmds_after_reopen = fr.enabled_after_reopen = 0u;
                    fr.max_u_after_reopen = 0.0;
                    status_after_reopen = 0;
                    if (r == 1) {
                        publish_can(&io, &m.frame, 1, m.t_us);
                    }
                    continue;
                }
                {
                    const int64_t left = (wake - now) < 5000 ? (wake - now) : 5000;
                    struct timespec ts = {0, (long)(left * 1000)};
                    nanosleep(&ts, NULL);
                }
                continue;
            }
            r = marv_can_recv_until(&bus, &m, wake); /* to the microsecond of the tick */
            if (r == MARV_CAN_E_CLOSED) {
                /* the controller's end of the serial line went away: a lost link; the drive
                 * stops the wheels through its command timeout and the run goes on (a new
                 * controller may open the line again) */
                fprintf(stderr, "marv_sim: the serial line was closed by the peer at %.2f s\n",
                        (double)(now - t0) * 1e-6);
                line_closed = 1;
                io.closed = 1;
                fr.line_closed_n++;
                fr.closed_s = (double)(now - t0) * 1e-6;
                continue;
            }
            if (r < 0) {
                snprintf(err, errlen, "bus: %s", marv_can_error(&bus));
                rc = MARV_SIM_LIVE_E_BUS;
                break;
            }
            if (r == 1) {
                const marv_can_frame *f = &m.frame;
                publish_can(&io, f, 1, m.t_us);
                if (f->id == MARV_PROTO_ID_STOP) {
                    marv_msg_stop stop;
                    if (marv_proto_unpack_stop(f, &stop) == MARV_OK && stop.request) {
                        if (!drv.estop) {
                            fprintf(stderr, "marv_sim: STOP frame received at %.2f s: wheels stopped\n",
                                    (double)(now - t0) * 1e-6);
                        }
                        drv.estop = 1;
                    }
                } else if (f->id == MARV_PROTO_ID_WHEEL_CMD) {
                    if (drv.started) {
                        /* to the drive through the faulty link of the commands */
                        marv_sim_link_push(&fr.cmd, f, now, t_run);
                        cmd_release(&io, &drv, &fr, now, t0, pl.p.track);
                    } else {
                        drive_cmd(&io, &drv, &fr, f, m.t_us, now, t0, pl.p.track);
                    }
                } else if (f->id == MARV_PROTO_ID_CTRL_STATUS1) {
                    if (marv_proto_checker_check(&chk_st1, f, now_ms) == MARV_OK &&
                        marv_proto_unpack_ctrl_status1(f, &s1) == MARV_OK) {
                        const double ts = (double)(now - t0) * 1e-6;
                        have_s1 = 1;
                        fr.last_mode = (int)s1.mode;
                        fr.last_faults = s1.faults;
                        if (s1.mode == MARV_MODE_FAULT && fr.first_fault_s < 0.0) {
                            fr.first_fault_s = ts;
                            fr.first_fault_bits = s1.faults;
                        }
                        if ((s1.mode == MARV_MODE_STOPPING || s1.mode == MARV_MODE_DONE) &&
                            fr.first_stopping_s < 0.0) {
                            fr.first_stopping_s = ts;
                        }
                        if (fr.reopened_n > 0 && !status_after_reopen) {
                            status_after_reopen = 1;
                            fr.mode_after_reopen = (int)s1.mode;
                            fr.faults_after_reopen = s1.faults;
                        }
                    }
                } else if (f->id == MARV_PROTO_ID_CTRL_STATUS2) {
                    marv_msg_ctrl_status2 s2;
                    if (have_s1 && marv_proto_checker_check(&chk_st2, f, now_ms) == MARV_OK &&
                        marv_proto_unpack_ctrl_status2(f, &s2) == MARV_OK) {
                        st.utime = m.t_us;
                        st.t_s = (double)(now - t0) * 1e-6;
                        st.mode = (int8_t)s1.mode;
                        st.fault = (int16_t)(s1.faults & 0x7FFF);
                        st.K1 = (double)s2.k1_milli * 1e-3;
                        st.K2 = marv_to_double(cfg.gains.K2);
                        st.ku = (double)s2.ku_milli * 1e-3;
                        st.kw = (double)s2.kw_milli * 1e-3;
                        st.cross_track_m = (double)s1.cross_track_mm * 1e-3;
                        st.u0ref = (double)s1.u0ref_mm_s * 1e-3;
                        st.w0ref = (double)s2.w0ref_mrad_s * 1e-3;
                        marv_ctrl_status_t_publish(io.lcm, MARV_CHANNEL_CTRL_STATUS, &st);
                        marv_sim_metrics_controller(&met, pl.t, (int)s1.mode, s1.faults, 0,
                                                    st.K1 < marv_to_double(cfg.gains.K1) - 1e-3, st.K1, st.ku,
                                                    st.kw);
                        have_s1 = 0;
                    }
                }
            }
            continue;
        }
        /* 2. the plant over one tick, with what the drive applies */
        {
            /* the drive's watchdog on the plant's time (the start of this tick): a drive does
             * not stall with this process, so while the plant catches up after a stall the
             * commands are judged at the instants being simulated, not at the wall clock */
            const uint32_t plant_ms = (uint32_t)((next - t0) / 1000);
            const int expired = marv_cmd_watchdog_expired(&drv.wd, plant_ms);
            int stopped;
            double u, w;
            if (expired && drv.last_enable) {
                /* the commands it was following stopped coming: the drive stops on its own */
                drv.timed_out = 1;
                drv.last_enable = 0;
                if (fr.n_stops < DRIVE_STOPS_MAX) {
                    fr.stop_last_cmd_s[fr.n_stops] = drv.last_cmd_s;
                    fr.stop_s[fr.n_stops] = (double)plant_ms * 1e-3;
                    fr.n_stops++;
                }
            }
            stopped = drv.estop || expired || !drv.last_enable;
            u = stopped ? 0.0 : drv.u_ref;
            w = stopped ? 0.0 : drv.w_ref;
            marv_sim_plant_saturate(&pl.p, u, w, &io.u_drive, &io.w_drive);
            if (fr.reopened_n > 0 && fabs(io.u_drive) > fr.max_u_after_reopen) {
                fr.max_u_after_reopen = fabs(io.u_drive);
            }
            if (drv.started || opt->startup_timeout_s <= 0.0) {
                rc = marv_sim_plant_step(&pl, u, w, (double)opt->tick_ms * 1e-3);
                if (rc != MARV_SIM_OK) {
                    snprintf(err, errlen, "plant: %s", marv_sim_strerror(rc));
                    rc = MARV_SIM_BATCH_E_PLANT;
                    break;
                }
                marv_sim_metrics_plant(&met, &pl, (double)opt->tick_ms * 1e-3);
            } else if ((double)(now - t_wait0) * 1e-6 > opt->startup_timeout_s) {
                snprintf(err, errlen, "no valid WHEEL_CMD from the controller within %.0f s "
                         "(is the controller running on this bus?)", opt->startup_timeout_s);
                rc = MARV_SIM_LIVE_E_NO_CONTROLLER;
                break;
            } else {
                /* wait for the controller: the clock of the run starts with its first command
                 * (the sensor frames go out all the time: the controller starts from them) */
                t0 += tick_us;
                next_state += tick_us;
                next_path += tick_us;
            }
        }
        next += tick_us;
        /* an operator's STOP frame (injected): on the bus for the controller, and the drive
         * on the same bus latches it */
        if (t_run >= next_stop) {
            marv_can_frame f;
            marv_msg_stop stop;
            stop.request = 1u;
            if (marv_proto_pack_stop(&stop, &f) == MARV_OK) {
                bus_send(&io, &f);
            }
            fr.stops_sent++;
            if (fr.stop_sent_s < 0.0) {
                fr.stop_sent_s = t_run;
            }
            if (!drv.estop) {
                fprintf(stderr, "marv_sim: STOP frame sent (injected) at %.2f s: wheels stopped\n",
                        t_run);
            }
            drv.estop = 1;
            next_stop = marv_sim_faults_next_stop(&sc->faults, next_stop + 1e-9);
        }
        /* 3. sensors at 50 Hz (held back during an injected stall, then sent in a burst) */
        if (opt->stall_ms > 0) {
            stalled = (int)(((now - t0) / 1000) % opt->stall_every_ms) >= opt->stall_every_ms -
                                                                            opt->stall_ms;
            if (!stalled) {
                sensor_flush(&held, &fr, now, t_run);
            }
        }
        /* on the plant's time (next = the end of the tick just simulated), not the wall
         * clock: after a stall of this process the plant catches up tick by tick, and each
         * frame must carry the sample of its own 20-ms instant (late, in a burst, as a real
         * stalled drive would deliver them), not five samples of one 5-ms stretch under
         * consecutive counters */
        if (next >= next_sensor) {
            marv_can_frame f;
            marv_msg_wheel_odom od;
            marv_msg_hitch h;
            unsigned valid = 0u;
            const uint32_t sample_ms = (uint32_t)((next - t0) / 1000);
            const int expired = marv_cmd_watchdog_expired(&drv.wd, sample_ms);
            marv_sim_sensors_sample(&sens, &pl, &meas);
            memset(&od, 0, sizeof(od));
            od.left_ticks = meas.wheel_ticks[0] & MARV_PROTO_TICKS_MASK;
            od.right_ticks = meas.wheel_ticks[1] & MARV_PROTO_TICKS_MASK;
            od.drive_enabled = (uint8_t)(!drv.estop && !expired && drv.last_enable);
            od.cmd_timeout = (uint8_t)(drv.timed_out || (drv.last_enable && expired));
            od.estop = (uint8_t)drv.estop;
            od.counter = c_odom;
            c_odom = marv_proto_counter_next(c_odom);
            if (marv_sim_faults_silent(&sc->faults, MARV_PROTO_ID_WHEEL_ODOM, t_run)) {
                fr.silenced++; /* the drive stopped answering: its counter runs on */
            } else if (marv_proto_pack_wheel_odom(&od, &f) == MARV_OK) {
                sensor_send(&held, stalled, &f, &fr, now, t_run);
            }
            memset(&h, 0, sizeof(h));
            for (i = 1; i <= n && i <= (int)MARV_PROTO_HITCH_MAX; ++i) {
                h.count[i - 1] = meas.hitch_count[i];
                valid |= 1u << (i - 1);
            }
            if (sc->faults.n > 0) {
                uint32_t cnt[MARV_SIM_MAX_ELEMENTS];
                for (i = 1; i <= n && i < MARV_SIM_MAX_ELEMENTS; ++i) {
                    cnt[i] = meas.hitch_count[i];
                }
                marv_sim_hitch_faults_apply(&hfaults, pl.t, n, sp.hitch_counts_per_rev, cnt,
                                            &valid);
                for (i = 1; i <= n && i <= (int)MARV_PROTO_HITCH_MAX; ++i) {
                    h.count[i - 1] = cnt[i];
                }
            }
            h.valid = (uint8_t)valid;
            h.counter = c_hitch;
            c_hitch = marv_proto_counter_next(c_hitch);
            if (marv_sim_faults_silent(&sc->faults, MARV_PROTO_ID_HITCH, t_run)) {
                fr.silenced++;
            } else if (marv_proto_pack_hitch(&h, &f) == MARV_OK) {
                sensor_send(&held, stalled, &f, &fr, now, t_run);
            }
            next_sensor += (int64_t)opt->sensor_period_ms * 1000;
        }
        sensor_release(&io, &fr, now, t_run);
        if (next >= next_state) {
            publish_state(&io, &pl, pl.t);
            next_state += (int64_t)opt->state_period_ms * 1000;
        }
        if (now >= next_path) {
            marv_sim_metrics_path(&met, &pl, 0);
            next_path += (int64_t)cfg.period_ms * 1000;
        }
        if (now >= next_hb) {
            marv_can_frame f;
            marv_msg_heartbeat hb;
            hb.node_id = MARV_PROTO_NODE_DRIVE;
            hb.state = drv.estop ? MARV_PROTO_STATE_STOPPED : MARV_PROTO_STATE_OPERATIONAL;
            hb.uptime_ms = now_ms;
            hb.counter = c_hb;
            c_hb = marv_proto_counter_next(c_hb);
            if (marv_proto_pack_heartbeat(&hb, &f) == MARV_OK) {
                bus_send(&io, &f);
            }
            next_hb += 1000000;
        }
        if (now >= next_info) {
            publish_run_info(&io, sc, json);
            next_info += 1000000;
        }
        if (pl.jackknifed || pl.t >= duration - 1e-9) {
            break;
        }
        lcm_handle_timeout(io.lcm, 0);
    }
    if (rc == 0 || rc == MARV_SIM_OK) {
        rc = MARV_OK;
    }
    publish_state(&io, &pl, pl.t);
    marv_sim_metrics_finish(&met, &pl);
    res->control_steps = drv.accepted;
    if (opt->stats_out != NULL) {
        const marv_can_stats *cs = marv_can_get_stats(&bus);
        fprintf(opt->stats_out,
                "{\"wheel_cmd\": {\"accepted\": %u, \"bad_len\": %u, \"bad_crc\": %u, "
                "\"repeated\": %u, \"stale\": %u, \"jump\": %u, \"missed\": %u, "
                "\"resyncs\": %u}, "
                "\"can\": {\"tx\": %llu, "
                "\"rx\": %llu, \"tx_dropped\": %llu, \"tx_errors\": %llu}, \"estop\": %d, "
                "\"sensor_stalls\": {\"stalls\": %u, \"frames_held\": %u}, "
                "\"pauses\": %u, ",
                drv.chk.stats.accepted, drv.chk.stats.bad_len, drv.chk.stats.bad_crc,
                drv.chk.stats.repeated, drv.chk.stats.stale, drv.chk.stats.jump,
                drv.chk.stats.missed, drv.chk.stats.resyncs, (unsigned long long)cs->tx_frames,
                (unsigned long long)cs->rx_frames, (unsigned long long)cs->tx_dropped,
                (unsigned long long)io.can_tx_errors, drv.estop, held.stalls, held.held_total,
                pauses);
        print_fault_report(opt->stats_out, &sc->faults, &fr, hfaults.invalid_readings,
                           hfaults.altered_readings);
        fprintf(opt->stats_out, "}\n");
    }
    /* On a pty the controller is the only peer: keep the line open (and the wheels stopped)
     * until it has stopped and closed its end, or 3 s, so it is not cut off mid-run. */
    if (opt->pty_fd >= 0 && !line_closed) {
        const int64_t until = mono_us() + 3000000;
        marv_can_msg m;
        printf("marv_sim: run over, waiting for the controller to close the line\n");
        fflush(stdout);
        while (mono_us() < until && marv_can_recv(&bus, &m, 50) >= 0) {
        }
    }
    free(json);
    lcm_destroy(io.lcm);
    marv_can_close(&bus);
    return rc;
}
