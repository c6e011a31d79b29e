/* marv_controller: the Linux port of the controller. It runs the firmware core at the control
 * rate (10 Hz) on an absolute-time schedule (clock_nanosleep-free: poll() on the bus until the
 * next deadline of CLOCK_MONOTONIC), reads the sensor frames (WHEEL_ODOM, HITCH) and writes the
 * wheel command (WHEEL_CMD), its status (CTRL_STATUS1/2) and a heartbeat. On SIGINT/SIGTERM it
 * commands a stop (enable = 0, zero speeds) and exits 0.
 *
 *   marv_controller --can IFACE | --serial DEV  --scenario FILE [--case NAME] [--method M]
 *                   [--duration S] [--timing FILE] [--rt-priority N]
 */
#define _GNU_SOURCE
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "marv/marv_controller.h"
#include "marv/marv_protocol.h"
#include "marv_linux/can_transport.h"
#include "marv_linux/realtime.h"
#include "marv/marv_mission.h"
#include "marv_mission/mission.h"

static volatile sig_atomic_t g_signal = 0;

static void on_signal(int sig) { g_signal = sig; }

static int64_t wall_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

/* CLOCK_MONOTONIC in us: the same clock as the transport's receive deadlines */
static int64_t mono_us(void) { return marv_can_mono_us(); }

static const char usage[] =
    "usage: marv_controller (--can IFACE | --serial DEV) --scenario FILE [options]\n"
    "\n"
    "Runs the marv controller core at its control rate on a CAN bus: reads WHEEL_ODOM and\n"
    "HITCH frames, sends WHEEL_CMD, CTRL_STATUS1/2 and a heartbeat. SIGINT/SIGTERM: stop, exit 0.\n"
    "\n"
    "  --can IFACE      SocketCAN interface (vcan0, can0)\n"
    "  --serial DEV     SLCAN (Lawicel ASCII) over a tty or pty\n"
    "  --scenario FILE  the scenario (path, speed, vehicle, gains, method, limits)\n"
    "  --case NAME      the case of a multi-case file (default: the first)\n"
    "  --method M       override the scenario's gain-adjustment method\n"
    "  --duration S     stop after S seconds (default: the scenario's duration + 1 s)\n"
    "  --sync-ms MS     sensor-synchronised step: wait for the first odometry and hitch\n"
    "                   frames that arrive after (deadline - lead), at most until\n"
    "                   (deadline + MS), and step at once (default 25, a little more than\n"
    "                   the 20-ms sensor period; 0: free-running, step at each deadline)\n"
    "  --sync-lead-ms MS  the lead (default 10, half the sensor period, 0..50): frames that\n"
    "                   come just before the deadline are used at once instead of waiting\n"
    "                   a whole sensor period for the next ones\n"
    "  --stale-periods N  sensor data older than N control periods stops the vehicle\n"
    "                   (default 3 = 300 ms; more only for slow emulated machines)\n"
    "  --timing FILE    one line per control step: deadline and start of the step (monotonic\n"
    "                   us), the command's send time and the newest sensor frame's receive time\n"
    "                   stamp (realtime us, kernel stamp on SocketCAN): jitter and latency\n"
    "  --sample-times counter|rx  the time of each odometry and hitch sample: rebuilt from\n"
    "                   the frames' counters on the sensors' 20-ms grid (default), or the\n"
    "                   receive time (rx: only to show what bursts of late frames do)\n"
    "  --rt-priority N  run as a real-time task: SCHED_FIFO priority N (1..99) and memory\n"
    "                   locked (mlockall); needs root or CAP_SYS_NICE + CAP_IPC_LOCK; if it\n"
    "                   cannot be had the program says why and exits 1 (default: off)\n"
    "exit: 0 ok or stopped by a signal, 1 a bus or controller failure, 2 bad usage/scenario\n";

typedef struct {
    const char *can, *serial, *scenario, *case_name, *method, *timing;
    double duration;
    long stale_periods;
    long sync_ms;
    long sync_lead_ms;
    long rt_priority;
    int rx_stamps;
} options;

static int parse(int argc, char **argv, options *o)
{
    int i;
    memset(o, 0, sizeof(*o));
    o->sync_ms = 25;
    o->sync_lead_ms = 10;
    for (i = 1; i < argc; ++i) {
        const char *a = argv[i];
        const int v = i + 1 < argc;
        if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            fputs(usage, stdout);
            return 1;
        } else if (strcmp(a, "--can") == 0 && v) {
            o->can = argv[++i];
        } else if (strcmp(a, "--serial") == 0 && v) {
            o->serial = argv[++i];
        } else if (strcmp(a, "--scenario") == 0 && v) {
            o->scenario = argv[++i];
        } else if (strcmp(a, "--case") == 0 && v) {
            o->case_name = argv[++i];
        } else if (strcmp(a, "--method") == 0 && v) {
            o->method = argv[++i];
        } else if (strcmp(a, "--timing") == 0 && v) {
            o->timing = argv[++i];
        } else if (strcmp(a, "--sync-ms") == 0 && v) {
            char *end;
            o->sync_ms = strtol(argv[++i], &end, 10);
            if (end == argv[i] || *end != '\0' || o->sync_ms < 0 || o->sync_ms > 50) {
                fprintf(stderr, "marv_controller: --sync-ms: an integer 0..50: '%s'\n", argv[i]);
                return 2;
            }
        } else if (strcmp(a, "--sample-times") == 0 && v) {
            ++i;
            if (strcmp(argv[i], "counter") == 0 || strcmp(argv[i], "rx") == 0) {
                o->rx_stamps = strcmp(argv[i], "rx") == 0;
            } else {
                fprintf(stderr, "marv_controller: --sample-times: counter or rx: '%s'\n", argv[i]);
                return 2;
            }
        } else if (strcmp(a, "--sync-lead-ms") == 0 && v) {
            char *end;
            o->sync_lead_ms = strtol(argv[++i], &end, 10);
            if (end == argv[i] || *end != '\0' || o->sync_lead_ms < 0 || o->sync_lead_ms > 50) {
                fprintf(stderr, "marv_controller: --sync-lead-ms: an integer 0..50: '%s'\n",
                        argv[i]);
                return 2;
            }
        } else if (strcmp(a, "--rt-priority") == 0 && v) {
            char *end;
            o->rt_priority = strtol(argv[++i], &end, 10);
            if (end == argv[i] || *end != '\0' || o->rt_priority < MARV_RT_PRIO_MIN ||
                o->rt_priority > MARV_RT_PRIO_MAX) {
                fprintf(stderr, "marv_controller: --rt-priority: an integer 1..99: '%s'\n", argv[i]);
                return 2;
            }
        } else if (strcmp(a, "--stale-periods") == 0 && v) {
            char *end;
            o->stale_periods = strtol(argv[++i], &end, 10);
            if (end == argv[i] || *end != '\0' || o->stale_periods < 1 || o->stale_periods > 100) {
                fprintf(stderr, "marv_controller: --stale-periods: an integer 1..100: '%s'\n", argv[i]);
                return 2;
            }
        } else if (strcmp(a, "--duration") == 0 && v) {
            char *end;
            o->duration = strtod(argv[++i], &end);
            if (end == argv[i] || *end != '\0' || !(o->duration > 0.0) || o->duration > 1e6) {
                fprintf(stderr, "marv_controller: --duration: not a positive number: '%s'\n", argv[i]);
                return 2;
            }
        } else {
            fprintf(stderr, "marv_controller: unknown option or missing value: '%s'\n%s", a, usage);
            return 2;
        }
    }
    if ((o->can == NULL) == (o->serial == NULL)) {
        fprintf(stderr, "marv_controller: give exactly one of --can IFACE or --serial DEV\n");
        return 2;
    }
    if (o->scenario == NULL) {
        fprintf(stderr, "marv_controller: --scenario FILE is required\n");
        return 2;
    }
    return 0;
}

typedef struct {
    marv_can_transport bus;
    uint8_t c_cmd, c_st1, c_st2, c_hb;
} link_state;

static void send_frame(link_state *l, const marv_can_frame *f)
{
    (void)marv_can_send(&l->bus, f);
}

static void send_command(link_state *l, float vl, float vr, int enable)
{
    marv_msg_wheel_cmd c;
    marv_can_frame f;
    c.left_mm_s = (int32_t)lrintf(vl * 1000.0f);
    c.right_mm_s = (int32_t)lrintf(vr * 1000.0f);
    c.enable = (uint8_t)(enable ? 1 : 0);
    c.counter = l->c_cmd;
    l->c_cmd = marv_proto_counter_next(l->c_cmd);
    if (marv_proto_pack_wheel_cmd(&c, &f) == MARV_OK) {
        send_frame(l, &f);
    }
}

static void send_status(link_state *l, const marv_controller_outputs *o)
{
    marv_msg_ctrl_status1 s1;
    marv_msg_ctrl_status2 s2;
    marv_can_frame f;
    s1.faults = o->faults;
    s1.cross_track_mm = (int32_t)lrintf(o->cross_track_m * 1000.0f);
    s1.u0ref_mm_s = (int32_t)lrintf(o->u0_cmd * 1000.0f);
    s1.mode = (uint8_t)o->mode;
    s1.counter = l->c_st1;
    l->c_st1 = marv_proto_counter_next(l->c_st1);
    if (marv_proto_pack_ctrl_status1(&s1, &f) == MARV_OK) {
        send_frame(l, &f);
    }
    s2.w0ref_mrad_s = (int32_t)lrintf(o->w0_cmd * 1000.0f);
    s2.k1_milli = (int32_t)lrintf(o->gains.K1 * 1000.0f);
    s2.ku_milli = (int32_t)lrintf(o->gains.ku * 1000.0f);
    s2.kw_milli = (int32_t)lrintf(o->gains.kw * 1000.0f);
    s2.counter = l->c_st2;
    l->c_st2 = marv_proto_counter_next(l->c_st2);
    if (marv_proto_pack_ctrl_status2(&s2, &f) == MARV_OK) {
        send_frame(l, &f);
    }
}

static void send_heartbeat(link_state *l, uint8_t state, uint32_t uptime_ms)
{
    marv_msg_heartbeat hb;
    marv_can_frame f;
    hb.node_id = MARV_PROTO_NODE_CONTROLLER;
    hb.state = state;
    hb.uptime_ms = uptime_ms;
    hb.counter = l->c_hb;
    l->c_hb = marv_proto_counter_next(l->c_hb);
    if (marv_proto_pack_heartbeat(&hb, &f) == MARV_OK) {
        send_frame(l, &f);
    }
}

/* Newest sensor data, kept between control steps. */
typedef struct {
    marv_proto_checker chk_odom, chk_hitch;
    marv_proto_stamper st_odom, st_hitch; /* sample times from the frames' counters */
    int have_odom, have_hitch, new_odom, new_hitch, stop;
    uint32_t n_odom, n_hitch; /* frames accepted so far */
    uint32_t ticks[2], hitch[MARV_MAX_TRAILERS + 1];
    uint32_t odom_ms, hitch_ms;
    int64_t last_sensor_t_us; /* receive time stamp of the newest sensor frame */
    int rx_stamps;            /* 1: sample time = receive time (--sample-times rx) */
    uint32_t last_rx_ms;      /* receive times never go backwards (a frame older than 1 s
                                 is stamped "now", a younger one with its own stamp) */
} sensors;

static void take_frame(sensors *s, const marv_can_msg *m, uint32_t now_ms, int n)
{
    const marv_can_frame *f = &m->frame;
    if (((now_ms - s->last_rx_ms) & 0x80000000u) != 0u) {
        now_ms = s->last_rx_ms;
    }
    s->last_rx_ms = now_ms;
    if (f->id == MARV_PROTO_ID_WHEEL_ODOM) {
        marv_msg_wheel_odom od;
        if (marv_proto_checker_check(&s->chk_odom, f, now_ms) == MARV_OK &&
            marv_proto_unpack_wheel_odom(f, &od) == MARV_OK) {
            s->ticks[0] = od.left_ticks;
            s->ticks[1] = od.right_ticks;
            s->have_odom = s->new_odom = 1;
            s->n_odom++;
            /* the sample time on the sender's 20-ms grid, not the receive time: frames that
             * a stall delivered in a burst would otherwise give ds over ~0 ms */
            s->odom_ms = s->rx_stamps ? now_ms : marv_proto_stamper_update(&s->st_odom, f, now_ms);
            s->last_sensor_t_us = m->t_us;
        }
    } else if (f->id == MARV_PROTO_ID_HITCH) {
        marv_msg_hitch h;
        int i, ok = 1;
        if (marv_proto_checker_check(&s->chk_hitch, f, now_ms) == MARV_OK &&
            marv_proto_unpack_hitch(f, &h) == MARV_OK) {
            for (i = 1; i <= n; ++i) {
                ok = ok && ((h.valid >> (i - 1)) & 1u);
            }
            if (ok) { /* an invalid reading is no reading: it goes stale and the guard stops */
                for (i = 1; i <= n; ++i) {
                    s->hitch[i] = h.count[i - 1];
                }
                s->have_hitch = s->new_hitch = 1;
                s->n_hitch++;
                s->hitch_ms = s->rx_stamps ? now_ms
                                           : marv_proto_stamper_update(&s->st_hitch, f, now_ms);
                s->last_sensor_t_us = m->t_us;
            }
        }
    } else if (f->id == MARV_PROTO_ID_STOP) {
        marv_msg_stop st;
        if (marv_proto_unpack_stop(f, &st) == MARV_OK && st.request) {
            s->stop = 1;
        }
    }
}

/* Receive until `deadline_us` (CLOCK_MONOTONIC), and at least everything already queued
 * (so a step that starts late still sees the newest frames). 0, or -1 on a bus failure. */
/* The controller-clock millisecond at which frame m was received: its receive time stamp
 * (the kernel's on SocketCAN, CLOCK_REALTIME) carried over to CLOCK_MONOTONIC, so a frame
 * that waited in the socket while this process was not scheduled keeps its arrival time. */
static uint32_t rx_ms(const marv_can_msg *m, int64_t t0)
{
    const int64_t mono = mono_us(), age = wall_us() - m->t_us;
    const int64_t at = (m->t_us > 0 && age >= 0 && age < 1000000) ? mono - age : mono;
    return (uint32_t)((at > t0 ? at - t0 : 0) / 1000);
}

static int pump(link_state *l, sensors *s, int64_t deadline_us, int64_t t0, int n)
{
    for (;;) {
        marv_can_msg m;
        const int64_t now = mono_us();
        const int late = now >= deadline_us;
        int r;
        if (g_signal) {
            return 0;
        }
        r = marv_can_recv_until(&l->bus, &m, late ? 0 : deadline_us);
        if (late && r == 0) {
            return 0;
        }
        if (r < 0) {
            return -1;
        }
        if (r == 1) {
            take_frame(s, &m, rx_ms(&m, t0), n);
        }
    }
}

/* Receive at most one frame, waiting until `until_us`. 0 (a frame or a timeout), -1 on error. */
static int pump_one(link_state *l, sensors *s, int64_t until_us, int64_t t0, int n)
{
    marv_can_msg m;
    const int64_t now = mono_us();
    int r;
    if (now >= until_us) {
        return 0;
    }
    r = marv_can_recv_until(&l->bus, &m, until_us);
    if (r < 0) {
        return -1;
    }
    if (r == 1) {
        take_frame(s, &m, rx_ms(&m, t0), n);
    }
    return 0;
}

/* Wait (at most until `until_us`) for a WHEEL_ODOM and a HITCH frame newer than the ones
 * already taken. 0 (both came, a timeout or a signal), -1 on a bus error. */
static int wait_fresh_pair(link_state *l, sensors *s, int64_t until_us, int64_t t0, int n)
{
    const uint32_t n0 = s->n_odom, h0 = s->n_hitch;
    while (!g_signal && (s->n_odom == n0 || s->n_hitch == h0) && mono_us() < until_us) {
        if (pump_one(l, s, until_us, t0, n) != 0) {
            return -1;
        }
    }
    return 0;
}

/* Sample times start again from the next frames (a new time base). */
static void reset_stampers(sensors *s)
{
    marv_proto_stamper_init_default(&s->st_odom, MARV_PROTO_ID_WHEEL_ODOM);
    marv_proto_stamper_init_default(&s->st_hitch, MARV_PROTO_ID_HITCH);
}

int main(int argc, char **argv)
{
    options o;
    static marv_mission mission;
    marv_mission_params mp;
    marv_controller_config cfg;
    marv_controller ctrl;
    marv_controller_outputs out;
    link_state l;
    sensors s;
    marv_can_options co;
    marv_pose tractor;
    float gamma0[MARV_MAX_TRAILERS + 1];
    char err[1024];
    struct sigaction sa;
    FILE *timing = NULL;
    int rc, i, n, exit_code = 0;
    int64_t t0, deadline;
    uint32_t k, n_steps, overruns = 0;

    rc = parse(argc, argv, &o);
    if (rc != 0) {
        return rc == 1 ? 0 : rc;
    }
    rc = marv_mission_load_file(o.scenario, o.case_name, &mission, err, sizeof(err));
    if (rc == MARV_MISSION_E_NO_CASE) {
        fprintf(stderr, "marv_controller: no case '%s' in %s\n", o.case_name, o.scenario);
        return 2;
    }
    if (rc != 0) {
        fprintf(stderr, "%s\n", err);
        return 2;
    }
    if (o.method != NULL && marv_mission_apply_method(&mission, o.method) != 0) {
        fprintf(stderr, "marv_controller: --method: unknown method '%s'\n", o.method);
        return 2;
    }
    rc = marv_mission_to_params(&mission, &mp);
    if (rc == 0) {
        rc = marv_mission_controller_config(&mp, &cfg);
    }
    if (rc != 0) {
        fprintf(stderr, "marv_controller: %s: rejected by the controller (code %d)\n",
                marv_mission_section_of_code(rc), rc);
        return 2;
    }
    cfg.est.counter_bits = MARV_PROTO_TICKS_BITS; /* WHEEL_ODOM carries 24-bit counters */
    if (o.stale_periods > 0) {
        cfg.sup.stale_periods = (uint32_t)o.stale_periods;
    }
    if (cfg.est.max_tick_step >= (1u << (MARV_PROTO_TICKS_BITS - 1u))) {
        cfg.est.max_tick_step = (1u << (MARV_PROTO_TICKS_BITS - 1u)) - 1u;
    }
    /* the known start pose: the mission's control point and chain, back to the tractor */
    if (marv_mission_start_pose(&mp, &cfg, &tractor, gamma0) != 0) {
        fprintf(stderr, "marv_controller: the scenario's initial pose is invalid\n");
        return 2;
    }
    n = mission.vehicle.n_trailers;
    n_steps = (uint32_t)ceil(((o.duration > 0.0) ? o.duration : mission.duration_s + 1.0) *
                             1000.0 / (double)cfg.period_ms);

    if (o.rt_priority > 0) {
        /* before the bus is opened: a refusal needs no clean-up, and every page the run
         * touches later is locked as it is mapped (MCL_FUTURE) */
        if (marv_linux_realtime((int)o.rt_priority, err, sizeof(err)) != 0) {
            fprintf(stderr, "marv_controller: --rt-priority: %s\n", err);
            return 1;
        }
        fprintf(stderr, "marv_controller: running as SCHED_FIFO priority %ld, memory locked\n",
                o.rt_priority);
    }
    marv_can_default_options(&co);
    memset(&l, 0, sizeof(l));
    rc = o.can != NULL ? marv_can_open_socketcan(&l.bus, o.can, &co)
                       : marv_can_open_slcan(&l.bus, o.serial, &co);
    if (rc != 0) {
        fprintf(stderr, "marv_controller: %s: %s\n", o.can ? o.can : o.serial, marv_can_error(&l.bus));
        return 1;
    }
    if (o.timing != NULL && (timing = fopen(o.timing, "w")) == NULL) {
        fprintf(stderr, "marv_controller: cannot write %s: %s\n", o.timing, strerror(errno));
        marv_can_close(&l.bus);
        return 2;
    }
    memset(&sa, 0, sizeof(sa));
    sa.sa_handler = on_signal;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);

    /* wait for the first sensor frames: the estimator starts from those counts */
    memset(&s, 0, sizeof(s));
    marv_proto_checker_init_default(&s.chk_odom, MARV_PROTO_ID_WHEEL_ODOM);
    marv_proto_checker_init_default(&s.chk_hitch, MARV_PROTO_ID_HITCH);
    reset_stampers(&s);
    s.rx_stamps = o.rx_stamps;
    t0 = mono_us();
    while (!(s.have_odom && s.have_hitch) && !g_signal) {
        if (mono_us() - t0 > 10000000) {
            fprintf(stderr, "marv_controller: no WHEEL_ODOM/HITCH frames within 10 s on %s "
                            "(is the drive, or marv_sim live, on this bus?)\n",
                    o.can ? o.can : o.serial);
            marv_can_close(&l.bus);
            return 1;
        }
        if (pump(&l, &s, mono_us() + 100000, t0, n) != 0) {
            fprintf(stderr, "marv_controller: bus: %s\n", marv_can_error(&l.bus));
            marv_can_close(&l.bus);
            return 1;
        }
    }
    /* lock the schedule to the sensors' phase: the frames above may have waited in a buffer,
     * so take one more fresh odometry + hitch pair and start the clock when it is complete.
     * Each later step then finds its frames near its deadline, in the middle of the window
     * (deadline - lead, deadline + sync_ms), far from either edge. */
    if (o.sync_ms > 0 && !g_signal && wait_fresh_pair(&l, &s, mono_us() + 200000, t0, n) != 0) {
        fprintf(stderr, "marv_controller: bus: %s\n", marv_can_error(&l.bus));
        marv_can_close(&l.bus);
        return 1;
    }
    if (g_signal) {
        marv_can_close(&l.bus);
        return 0;
    }
    t0 = mono_us();
    s.odom_ms = s.hitch_ms = 0u;
    s.last_rx_ms = 0u;
    reset_stampers(&s); /* a new time base */
    rc = marv_controller_init(&ctrl, &cfg, 0u, &tractor, gamma0, s.ticks, s.hitch);
    if (rc == MARV_OK) {
        rc = marv_controller_start(&ctrl);
    }
    if (rc != MARV_OK) {
        fprintf(stderr, "marv_controller: the controller rejected the configuration (code %d)\n", rc);
        marv_can_close(&l.bus);
        return 2;
    }

    memset(&out, 0, sizeof(out));
    for (k = 0; k < n_steps && !g_signal; ++k) {
        marv_controller_inputs in;
        int64_t t_step;
        const int64_t period_us = (int64_t)cfg.period_ms * 1000;
        deadline = t0 + (int64_t)k * period_us;
        if (mono_us() - deadline > period_us) {
            /* overrun (the process was not scheduled for more than a period): skip the missed
             * steps instead of running them back to back on old data */
            const uint32_t k_now = (uint32_t)((mono_us() - t0) / period_us);
            overruns += k_now - k;
            k = k_now;
            deadline = t0 + (int64_t)k * period_us;
        }
        {
            /* sensor-synchronised: take the frames up to (deadline - lead); the step then waits
             * for the first odometry and hitch frames after that point. With the sensors'
             * phase anywhere but right at (deadline - lead) the step starts when they come,
             * whether just before or just after the deadline; without a lead, frames arriving
             * a little early would make it wait a whole sensor period for the next ones. */
            const int64_t lead = o.sync_ms > 0 ? (int64_t)o.sync_lead_ms * 1000 : 0;
            if (pump(&l, &s, deadline - lead, t0, n) != 0) {
                fprintf(stderr, "marv_controller: bus: %s\n", marv_can_error(&l.bus));
                exit_code = 1;
                break;
            }
        }
        if (o.sync_ms > 0 && k > 0u) { /* step 0 uses the frames that started the clock */
            /* the next pair, then whatever else is already waiting (a burst of late frames):
             * the step uses the newest samples there are, not the first of a burst */
            if (wait_fresh_pair(&l, &s, deadline + (int64_t)o.sync_ms * 1000, t0, n) != 0 ||
                pump(&l, &s, 0, t0, n) != 0) {
                fprintf(stderr, "marv_controller: bus: %s\n", marv_can_error(&l.bus));
                exit_code = 1;
                break;
            }
        }
        if (g_signal) {
            break;
        }
        t_step = mono_us();
        if (s.stop) {
            marv_controller_request_stop(&ctrl);
        }
        memset(&in, 0, sizeof(in));
        in.have_wheel = s.new_odom;
        in.wheel_time_ms = s.odom_ms;
        in.left_ticks = s.ticks[0];
        in.right_ticks = s.ticks[1];
        in.have_hitch = s.new_hitch;
        in.hitch_time_ms = s.hitch_ms;
        for (i = 1; i <= n; ++i) {
            in.hitch_counts[i] = s.hitch[i];
        }
        s.new_odom = s.new_hitch = 0;
        /* the step's clock is the time it actually runs: every frame pumped so far carries an
         * earlier (or equal) stamp, so none looks like it came from the future */
        (void)marv_controller_step(&ctrl, (uint32_t)((t_step - t0) / 1000), &in, &out);
        {
            const int64_t t_cmd = wall_us();
            send_command(&l, out.v_left_mps, out.v_right_mps, out.enable);
            if (timing != NULL) {
                fprintf(timing, "%lld %lld %lld %lld\n", (long long)deadline, (long long)t_step,
                        (long long)t_cmd, (long long)s.last_sensor_t_us);
            }
        }
        send_status(&l, &out);
        if (k % 10u == 0u) {
            send_heartbeat(&l, out.mode == MARV_MODE_FAULT ? MARV_PROTO_STATE_FAULT
                                                            : MARV_PROTO_STATE_OPERATIONAL,
                           (uint32_t)(k * cfg.period_ms));
        }
    }
    /* the end, a signal or a failure: command a stop */
    for (i = 0; i < 3; ++i) {
        send_command(&l, 0.0f, 0.0f, 0);
    }
    send_heartbeat(&l, MARV_PROTO_STATE_STOPPED, (uint32_t)((mono_us() - t0) / 1000));
    if (timing != NULL) {
        fclose(timing);
    }
    {
        const marv_proto_rx_stats *a = &s.chk_odom.stats, *b = &s.chk_hitch.stats;
        const marv_can_stats *cs = marv_can_get_stats(&l.bus);
        fprintf(stderr,
                "marv_controller: received WHEEL_ODOM %u ok, %u missed, %u resyncs (rejected: "
                "%u length, %u CRC, %u repeated, %u stale, %u jump), HITCH %u ok, %u missed, %u "
                "resyncs (rejected: %u length, %u CRC, %u repeated, %u stale, %u jump); bus rx "
                "%llu, malformed %llu, garbage bytes %llu; %u control periods skipped after "
                "overruns\n",
                a->accepted, a->missed, a->resyncs, a->bad_len, a->bad_crc, a->repeated,
                a->stale, a->jump, b->accepted, b->missed, b->resyncs, b->bad_len, b->bad_crc,
                b->repeated, b->stale, b->jump,
                (unsigned long long)cs->rx_frames, (unsigned long long)cs->rx_malformed,
                (unsigned long long)cs->rx_garbage_bytes, overruns);
        if (out.faults != 0u) {
            fprintf(stderr, "marv_controller: ended in mode %d with faults 0x%x\n", (int)out.mode,
                    (unsigned)out.faults);
        }
    }
    if (g_signal) {
        fprintf(stderr, "marv_controller: %s: stop commanded, exiting\n",
                g_signal == SIGINT ? "SIGINT" : "SIGTERM");
    }
    marv_can_close(&l.bus);
    return exit_code;
}
