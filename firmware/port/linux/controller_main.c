/* marv_controller: the Linux port of the controller node. A thin main around marv_node (the
 * same node as the Cortex-M firmware's, firmware/include/marv/marv_node.h) and the Linux CAN
 * transport: every received frame goes to the node, the frames it hands out go on the bus, and
 * the program sleeps (ppoll on the bus) until a frame arrives or the node's next deadline of
 * CLOCK_MONOTONIC. On SIGINT/SIGTERM the node ends (disabled zero commands) and it exits 0.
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
#include "marv/marv_math.h"
#include "marv/marv_node.h"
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
    "                   (deadline + MS), and step at once (default 25 at a 100-ms period, a\n"
    "                   little more than the 20-ms sensor period; a quarter of shorter\n"
    "                   periods; 0: free-running, step at each deadline)\n"
    "  --sync-lead-ms MS  the lead (default 10, half the sensor period, a tenth of shorter\n"
    "                   periods; 0..50): frames that come just before the deadline are used\n"
    "                   at once instead of waiting a whole sensor period for the next ones\n"
    "  --stale-periods N  sensor data older than N control periods stops the vehicle\n"
    "                   (default 3 = 300 ms; more only for slow emulated machines)\n"
    "  --timing FILE    one line per control step: deadline and start of the step (monotonic\n"
    "                   us), the command's send time and the newest sensor frame's receive time\n"
    "                   stamp (realtime us, kernel stamp on SocketCAN): jitter and latency\n"
    "  --sample-times counter|rx  the time of each odometry and hitch sample: rebuilt from\n"
    "                   the frames' counters on the sensors' 20-ms grid (default), or the\n"
    "                   receive time (rx: only to show what bursts of late frames do)\n"
    "  --ack-interrupted  an operator has checked the vehicle after an interrupted run: start\n"
    "                   although the drive reports a command timeout (by default a controller\n"
    "                   that finds the drive stopped by its watchdog, a run whose controller\n"
    "                   died, locks on the sensors but stays stopped: fault INTERRUPTED)\n"
    "  --rt-priority N  run as a real-time task: SCHED_FIFO priority N (1..99) and memory\n"
    "                   locked (mlockall); needs root or CAP_SYS_NICE + CAP_IPC_LOCK; if it\n"
    "                   cannot be had the program says why and exits 1 (default: off)\n"
    "exit: 0 ok or stopped by a signal, 1 a bus or controller failure during the run,\n"
    "      2 bad usage/scenario, or a bus that cannot be opened (missing, down, not CAN)\n";

typedef struct {
    const char *can, *serial, *scenario, *case_name, *method, *timing;
    double duration;
    long stale_periods;
    long sync_ms;
    long sync_lead_ms;
    long rt_priority;
    int rx_stamps;
    int ack_interrupted;
} options;

static int parse(int argc, char **argv, options *o)
{
    int i;
    memset(o, 0, sizeof(*o));
    o->sync_ms = -1; /* -1: the node's defaults for the mission's period */
    o->sync_lead_ms = -1;
    for (i = 1; i < argc; ++i) {
        const char *a = argv[i];
        const int v = i + 1 < argc;
        if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            fputs(usage, stdout);
            return 1;
        } else if (strcmp(a, "--ack-interrupted") == 0) {
            o->ack_interrupted = 1;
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

/* The controller-clock time at which frame m was received: its receive time stamp (the
 * kernel's on SocketCAN, CLOCK_REALTIME) carried over to CLOCK_MONOTONIC, so a frame that
 * waited in the socket while this process was not scheduled keeps its arrival time. */
static uint64_t rx_mono_us(const marv_can_msg *m)
{
    const int64_t mono = mono_us(), age = wall_us() - m->t_us;
    const int64_t at = (m->t_us > 0 && age >= 0 && age < 1000000) ? mono - age : mono;
    return at > 0 ? (uint64_t)at : 0u;
}

typedef struct {
    marv_can_transport bus;
    marv_node node;
    int64_t last_sensor_t_us; /* receive stamp (realtime) of the newest accepted sensor frame */
    uint64_t rx_ignored_flags; /* error/remote/extended frames not handed to the node */
} program;

/* Hands one received message to the node. */
static void take(program *p, const marv_can_msg *m)
{
    int rc;
    if ((m->flags & (MARV_CAN_F_ERR | MARV_CAN_F_RTR | MARV_CAN_F_EXT)) != 0u) {
        p->rx_ignored_flags++;
        return;
    }
    rc = marv_node_on_frame(&p->node, &m->frame, rx_mono_us(m));
    if (rc == MARV_OK &&
        (m->frame.id == MARV_PROTO_ID_WHEEL_ODOM || m->frame.id == MARV_PROTO_ID_HITCH)) {
        p->last_sensor_t_us = m->t_us;
    }
}

/* Waits for frames until `until_us` (monotonic) and hands over every frame that arrived,
 * draining the queue before it returns (so the next poll sees the newest samples).
 * 0 ok (frames or a timeout or a signal), -1 on a bus failure. */
static int receive(program *p, int64_t until_us)
{
    marv_can_msg m;
    int r = marv_can_recv_until(&p->bus, &m, until_us);
    while (r == 1) {
        take(p, &m);
        r = marv_can_recv_until(&p->bus, &m, 0);
    }
    return r < 0 ? -1 : 0;
}

int main(int argc, char **argv)
{
    options o;
    static marv_mission mission; /* a few kB of parsed document */
    /* the mission loader's only memory (no heap in firmware/): file, JSON tree and cases */
    static unsigned char loader_mem[MARV_MISSION_ARENA_BYTES];
    marv_arena loader_arena;
    marv_mission_params mp;
    marv_node_config ncfg;
    program p;
    marv_can_options co;
    char err[1024];
    struct sigaction sa;
    FILE *timing = NULL;
    const char *bus_name;
    int rc, i, exit_code = 0, shut = 0;
    uint32_t last_steps = 0u;
    const marv_node_status *st;
    int told_refusal = 0, told_timeout = 0;

    memset(&p, 0, sizeof(p));
    rc = parse(argc, argv, &o);
    if (rc != 0) {
        return rc == 1 ? 0 : rc;
    }
    /* the mission: a mission file, or a scenario file (its simulator-only keys are skipped) */
    marv_arena_init(&loader_arena, loader_mem, sizeof(loader_mem));
    rc = marv_mission_load_file(o.scenario, o.case_name, &loader_arena, &mission, err,
                                sizeof(err));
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
    marv_node_default_config(&ncfg);
    rc = marv_mission_to_params(&mission, &mp);
    if (rc == 0) {
        rc = marv_mission_controller_config(&mp, &ncfg.ctrl);
    }
    if (rc != 0) {
        fprintf(stderr, "marv_controller: %s: rejected by the controller (code %d)\n",
                marv_mission_section_of_code(rc), rc);
        return 2;
    }
    if (o.stale_periods > 0) {
        ncfg.ctrl.sup.stale_periods = (uint32_t)o.stale_periods;
    }
    /* the known start pose: the mission's control point and chain, back to the tractor */
    if (marv_mission_start_pose(&mp, &ncfg.ctrl, &ncfg.start_tractor, ncfg.start_gamma) != 0) {
        fprintf(stderr, "marv_controller: the mission's initial pose is invalid\n");
        return 2;
    }
    if (marv_node_steps_for(marv_from_double((o.duration > 0.0) ? o.duration : mission.duration_s + 1.0),
                            ncfg.ctrl.period_ms, &ncfg.max_steps) != MARV_OK) {
        fprintf(stderr, "marv_controller: the run is too long for the control period\n");
        return 2;
    }
    (void)marv_node_fit_sync(&ncfg); /* 25 ms / 10 ms at 100 ms, scaled to shorter periods */
    if (o.sync_ms >= 0) {
        ncfg.sync_window_us = (uint32_t)o.sync_ms * 1000u;
    }
    if (o.sync_lead_ms >= 0) {
        ncfg.sync_lead_us = (uint32_t)o.sync_lead_ms * 1000u;
    }
    ncfg.rx_sample_times = (uint8_t)(o.rx_stamps ? 1 : 0);
    /* a drive that was following a controller that died just before this one started has
     * timed out (300 ms) by the start, and says so (docs/faults.md) */
    ncfg.start_holdoff_us = 400000u;
    ncfg.ack_interrupted = (uint8_t)(o.ack_interrupted ? 1 : 0);
    rc = marv_node_init(&p.node, &ncfg, (uint64_t)mono_us());
    if (rc == MARV_NODE_E_SYNC) {
        fprintf(stderr, "marv_controller: --sync-ms %u + --sync-lead-ms %u (+ 4 ms) must be "
                        "shorter than the control period (%u ms)\n",
                (unsigned)(ncfg.sync_window_us / 1000u), (unsigned)(ncfg.sync_lead_us / 1000u),
                (unsigned)ncfg.ctrl.period_ms);
        return 2;
    }
    if (rc != MARV_OK) {
        fprintf(stderr, "marv_controller: the controller rejected the configuration (code %d)\n", rc);
        return 2;
    }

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
    bus_name = o.can != NULL ? o.can : o.serial;
    rc = o.can != NULL ? marv_can_open_socketcan(&p.bus, o.can, &co)
                       : marv_can_open_slcan(&p.bus, o.serial, &co);
    if (rc != 0) {
        fprintf(stderr, "marv_controller: %s: %s\n", bus_name, marv_can_error(&p.bus));
        if (rc == MARV_CAN_E_NOSUPPORT) {
            fprintf(stderr, "marv_controller: hint: `tools/marv run --bus uml` runs the closed "
                            "loop in a Linux guest that has vcan; `--serial DEV` uses SLCAN\n");
        }
        /* the bus named cannot be had (missing, down, not CAN, no CAN in the kernel,
         * refused): a usage problem, found before anything moved */
        return 2;
    }
    if (o.timing != NULL && (timing = fopen(o.timing, "w")) == NULL) {
        fprintf(stderr, "marv_controller: cannot write %s: %s\n", o.timing, strerror(errno));
        marv_can_close(&p.bus);
        return 2;
    }
    memset(&sa, 0, sizeof(sa));
    sa.sa_handler = on_signal;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);

    /* the loop: the node says what to send and when to look again; frames wake it earlier */
    st = marv_node_get_status(&p.node);
    for (;;) {
        marv_can_frame out[MARV_NODE_OUTBOX];
        uint64_t next = 0u;
        int64_t until;
        int k;
        const int64_t now = mono_us();
        if (g_signal && !shut) {
            marv_node_shutdown(&p.node); /* the end frames: stop commanded */
            shut = 1;
        }
        k = marv_node_poll(&p.node, (uint64_t)now, out, MARV_NODE_OUTBOX, &next);
        for (i = 0; i < k; ++i) {
            const int64_t t_send = wall_us();
            (void)marv_can_send(&p.bus, &out[i]);
            if (timing != NULL && out[i].id == MARV_PROTO_ID_WHEEL_CMD && st->steps != last_steps) {
                fprintf(timing, "%lld %lld %lld %lld\n", (long long)st->last_deadline_us,
                        (long long)st->last_step_us, (long long)t_send,
                        (long long)p.last_sensor_t_us);
                last_steps = st->steps;
            }
        }
        if (st->start_refused && !told_refusal) {
            fprintf(stderr, "marv_controller: the drive reports a command timeout from before "
                            "this start (a controller died mid-run): locked on the sensors, "
                            "staying stopped (fault INTERRUPTED); an operator checks the vehicle "
                            "and restarts with --ack-interrupted\n");
            told_refusal = 1;
        }
        if (st->drive_timeout_latched && !told_timeout) {
            fprintf(stderr, "marv_controller: the drive stopped on its own (command timeout) "
                            "for %u ms while commanded: fault DRIVE_TIMEOUT, stopped\n",
                    (unsigned)(MARV_NODE_DRIVE_TIMEOUT_US / 1000u));
            told_timeout = 1;
        }
        if (marv_node_finished(&p.node)) {
            break;
        }
        if (st->state == MARV_NODE_WAITING && st->startup_timeout) {
            fprintf(stderr, "marv_controller: no WHEEL_ODOM/HITCH frames within 10 s on %s "
                            "(is the drive, or marv_sim live, on this bus?)\n",
                    bus_name);
            exit_code = 1;
            break;
        }
        /* wake up at least every 100 ms (signals) */
        until = next > (uint64_t)(now + 100000) ? now + 100000 : (int64_t)next;
        if (receive(&p, until) != 0) {
            fprintf(stderr, "marv_controller: bus: %s\n", marv_can_error(&p.bus));
            exit_code = 1;
            if (!shut) {
                marv_node_shutdown(&p.node);
            }
            /* try to send the end frames once, then stop */
            k = marv_node_poll(&p.node, (uint64_t)mono_us(), out, MARV_NODE_OUTBOX, &next);
            for (i = 0; i < k; ++i) {
                (void)marv_can_send(&p.bus, &out[i]);
            }
            break;
        }
    }
    if (timing != NULL) {
        /* the step timing is a measurement: a truncated file must not pass for a whole one */
        const int werr = ferror(timing);
        if (fclose(timing) != 0 || werr != 0) {
            fprintf(stderr, "marv_controller: writing %s failed\n", o.timing);
            exit_code = 2;
        }
    }
    {
        const marv_proto_rx_stats *a = marv_node_rx_stats(&p.node, 0);
        const marv_proto_rx_stats *b = marv_node_rx_stats(&p.node, 1);
        const marv_can_stats *cs = marv_can_get_stats(&p.bus);
        const marv_controller_outputs *last = marv_node_last_outputs(&p.node);
        fprintf(stderr,
                "marv_controller: received WHEEL_ODOM %u ok, %u missed, %u resyncs (rejected: "
                "%u length, %u CRC, %u repeated, %u stale, %u jump), HITCH %u ok, %u missed, %u "
                "resyncs (rejected: %u length, %u CRC, %u repeated, %u stale, %u jump; %u "
                "invalid); bus rx %llu, malformed %llu, garbage bytes %llu; %u control steps, "
                "%u control periods skipped after overruns, %u steps without a fresh sensor "
                "pair; drive command timeouts seen %u\n",
                a->accepted, a->missed, a->resyncs, a->bad_len, a->bad_crc, a->repeated,
                a->stale, a->jump, b->accepted, b->missed, b->resyncs, b->bad_len, b->bad_crc,
                b->repeated, b->stale, b->jump, st->hitch_invalid,
                (unsigned long long)cs->rx_frames, (unsigned long long)cs->rx_malformed,
                (unsigned long long)cs->rx_garbage_bytes, st->steps, st->skipped_periods,
                st->sync_timeouts, st->drive_timeouts);
        if (st->start_failed) {
            fprintf(stderr, "marv_controller: the controller refused to start from the sensors' "
                            "counters (code %d)\n", st->ctrl_rc);
            exit_code = 2;
        }
        if (st->stop_latched) {
            fprintf(stderr, "marv_controller: stop latched (%s)\n",
                    st->stop_source == 1 ? "STOP frame"
                    : st->stop_source == 2 ? "the drive reported its emergency stop"
                                           : "the drive reported a fault");
        }
        if (last != NULL && last->faults != 0u) {
            fprintf(stderr, "marv_controller: ended in mode %d with faults 0x%x\n",
                    (int)last->mode, (unsigned)last->faults);
        }
    }
    if (g_signal) {
        fprintf(stderr, "marv_controller: %s: stop commanded, exiting\n",
                g_signal == SIGINT ? "SIGINT" : "SIGTERM");
    }
    marv_can_close(&p.bus);
    return exit_code;
}
