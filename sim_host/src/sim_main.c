/* marv_sim: the plant simulator. `marv_sim batch` runs scenarios in lockstep with the
 * controller core (no bus); `marv_sim live` runs the plant in real time on a CAN bus;
 * see `marv_sim --help`. */
#define _GNU_SOURCE
#include <ctype.h>
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "marv_sim/batch.h"
#include "marv_sim/lcmlog.h"
#include "marv_sim/live.h"
#include "marv_linux/realtime.h"

static const char usage[] =
    "usage: marv_sim batch SCENARIO.json [options]\n"
    "       marv_sim live SCENARIO.json --bus IFACE|slcan:DEV|pty [--lcm URL] [--duration S]\n"
    "                     [--case NAME|--index I] [--method M] [--json OUT] [--stats]\n"
    "                     [--rt-priority N]\n"
    "       marv_sim methods   (the method table: name TAB description per line)\n"
    "       marv_sim faults SPEC...  (checks fault specs, prints each one's canonical text)\n"
    "\n"
    "Runs every case of SCENARIO.json (one scenario or {\"cases\": [...]}) with the controller\n"
    "core in lockstep with the plant (RK4, 10 Hz control), prints one summary line per case.\n"
    "\n"
    "options:\n"
    "  --case NAME      run only the case called NAME\n"
    "  --index I        run only case number I (0-based)\n"
    "  --method M       override every case's gain-adjustment method (fixed, paper, ...)\n"
    "  --speed MPS      override every case's speed_mps\n"
    "  --json OUT       write the results: one object for one case, else {\"cases\": [...]}\n"
    "  --jsonl          print each result as one JSON line on stdout instead of the summary\n"
    "  --log OUT        write an LCM log of the run (one case only)\n"
    "  --quiet          no summary lines\n"
    "  --memory         print this process's peak resident memory (VmHWM) on stderr at exit\n"
    "live mode (the plant as the robot's drive and hitch encoders, in real time):\n"
    "  --bus SPEC       a SocketCAN interface (vcan0, can:can0), slcan:/dev/ttyX, or pty:\n"
    "                   SLCAN on a new pseudo-terminal whose slave path is printed first as\n"
    "                   'PTY /dev/pts/N' (give it to marv_controller --serial)\n"
    "  --lcm URL        LCM provider (default $LCM_DEFAULT_URL, else udpm ttl=0)\n"
    "  --duration S     override the scenario's duration\n"
    "  --stats          print the bus statistics as JSON on stderr at the end\n"
    "  --sensor-stall EVERY_MS:STALL_MS  fault injection: every EVERY_MS hold the sensor\n"
    "                   frames back for STALL_MS, then send them in one burst (a stalled\n"
    "                   drive, bus or USB adapter)\n"
    "  --pause EVERY_MS:PAUSE_MS  fault injection: every EVERY_MS this process stops for\n"
    "                   PAUSE_MS (as if not scheduled; from the run's start, the first\n"
    "                   command); the plant then catches up\n"
    "  --rt-priority N  run as a real-time task (SCHED_FIFO priority N, 1..99, memory\n"
    "                   locked); exit 1 with the reason if that is not permitted\n"
    "fault injection (batch and live; docs/faults.md):\n"
    "  --fault SPEC     inject a fault, repeatable (up to 8 with the scenario's), SPEC is\n"
    "                   KIND[:KEY=VALUE,...]; bus faults (live only): loss:dir=D,p=P\n"
    "                   burst:dir=D,every=MS,len=MS delay:dir=D,ms=MS[,jitter=MS] dup:dir=D,p=P\n"
    "                   corrupt:dir=D,p=P[,bits=N] reorder:dir=D,p=P silent:frames=odom|hitch|all\n"
    "                   stop:at=S (D = sensor, cmd or both); plant side: hitch:mode=stuck|\n"
    "                   noise,std=C|jump,counts=C|spike,counts=C,p=P|invalid[,p=P][,hitch=K]\n"
    "                   ticks:left=N,right=N theta:scale=K lengths:scale=K\n"
    "                   hitch-offset:deg=D[,hitch=K]; every bus and hitch fault takes\n"
    "                   from=S,until=S (seconds of the run)\n"
    "  --fault-seed N   seed of the faults' random draws (default: the scenario's, else 1)\n"
    "exit: 0 ok, 1 a run failed, 2 bad usage, an invalid scenario or a bus that cannot be\n"
    "      opened (missing, down, not CAN)\n";

typedef struct {
    int live;
    const char *bus, *lcm;
    double duration;
    int stats;
    const char *file, *case_name, *method, *json, *log;
    long index;
    int have_speed, jsonl, quiet, memory;
    double speed;
    long rt_priority;
    int stall_every_ms, stall_ms;
    int pause_every_ms, pause_ms;
    marv_sim_fault_set faults; /* --fault, in order */
    int have_fault_seed;
    uint64_t fault_seed;
} options;

/* "EVERY:LEN" in ms with 0 < LEN < EVERY <= 1 h; 0 or -1. */
static int parse_every(const char *text, int *every, int *len)
{
    char *mid, *end;
    long e, l;
    errno = 0;
    if (!isdigit((unsigned char)text[0])) {
        return -1;
    }
    e = strtol(text, &mid, 10);
    if (errno != 0 || mid == text || *mid != ':' || !isdigit((unsigned char)mid[1])) {
        return -1;
    }
    l = strtol(mid + 1, &end, 10);
    if (errno != 0 || end == mid + 1 || *end != '\0' || l <= 0 || e <= l || e > 3600000) {
        return -1;
    }
    *every = (int)e;
    *len = (int)l;
    return 0;
}

static int parse_args(int argc, char **argv, options *o)
{
    int i;
    memset(o, 0, sizeof(*o));
    o->index = -1;
    marv_sim_faults_default(&o->faults);
    if (argc < 2 || strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0) {
        fputs(usage, argc < 2 ? stderr : stdout);
        return argc < 2 ? 2 : 1;
    }
    if (strcmp(argv[1], "methods") == 0) {
        /* the method table, one "name<TAB>description" line per method */
        size_t n, k;
        const marv_mission_method_info *t = marv_mission_method_table(&n);
        if (argc != 2) {
            fprintf(stderr, "marv_sim: methods takes no arguments\n");
            return 2;
        }
        for (k = 0; k < n; ++k) {
            printf("%s\t%s\n", t[k].name, t[k].description);
        }
        return 1;
    }
    if (strcmp(argv[1], "faults") == 0) {
        /* the fault specs checked, one canonical spec per line (docs/faults.md) */
        marv_sim_fault_set set;
        char text[MARV_SIM_FAULT_SPEC_MAX], ferr[400];
        int k;
        if (argc < 3) {
            fprintf(stderr, "marv_sim: faults needs at least one SPEC\n");
            return 2;
        }
        for (k = 2; k < argc; ++k) {
            marv_sim_faults_default(&set);
            if (marv_sim_faults_add(&set, argv[k], ferr, sizeof(ferr)) != 0) {
                fprintf(stderr, "marv_sim: --fault: %s\n", ferr);
                return 2;
            }
            marv_sim_fault_format(&set.f[0], text, sizeof(text));
            printf("%s\n", text);
        }
        return 1;
    }
    if (strcmp(argv[1], "live") == 0) {
        o->live = 1;
    } else if (strcmp(argv[1], "batch") != 0) {
        fprintf(stderr, "marv_sim: unknown command '%s' (batch or live)\n%s", argv[1], usage);
        return 2;
    }
    for (i = 2; i < argc; ++i) {
        const char *a = argv[i];
        const int has_val = i + 1 < argc;
        char *end = NULL;
        if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            fputs(usage, stdout);
            return 1;
        } else if (strcmp(a, "--jsonl") == 0) {
            o->jsonl = 1;
        } else if (strcmp(a, "--quiet") == 0) {
            o->quiet = 1;
        } else if (strcmp(a, "--memory") == 0) {
            o->memory = 1;
        } else if (strcmp(a, "--stats") == 0) {
            o->stats = 1;
        } else if (strcmp(a, "--bus") == 0 && has_val) {
            o->bus = argv[++i];
        } else if (strcmp(a, "--lcm") == 0 && has_val) {
            o->lcm = argv[++i];
        } else if (strcmp(a, "--duration") == 0 && has_val) {
            errno = 0;
            o->duration = strtod(argv[++i], &end);
            if (errno != 0 || end == argv[i] || *end != '\0' || !(o->duration > 0.0)) {
                fprintf(stderr, "marv_sim: --duration: not a positive number: '%s'\n", argv[i]);
                return 2;
            }
        } else if (strcmp(a, "--case") == 0 && has_val) {
            o->case_name = argv[++i];
        } else if (strcmp(a, "--method") == 0 && has_val) {
            o->method = argv[++i];
        } else if (strcmp(a, "--json") == 0 && has_val) {
            o->json = argv[++i];
        } else if (strcmp(a, "--log") == 0 && has_val) {
            o->log = argv[++i];
        } else if (strcmp(a, "--index") == 0 && has_val) {
            errno = 0;
            o->index = strtol(argv[++i], &end, 10);
            if (errno != 0 || end == argv[i] || *end != '\0' || o->index < 0) {
                fprintf(stderr, "marv_sim: --index: not a non-negative integer: '%s'\n", argv[i]);
                return 2;
            }
        } else if ((strcmp(a, "--sensor-stall") == 0 || strcmp(a, "--pause") == 0) &&
                   has_val) {
            int every, len;
            if (parse_every(argv[++i], &every, &len) != 0) {
                fprintf(stderr, "marv_sim: %s: EVERY_MS:LEN_MS with 0 < LEN_MS < EVERY_MS: "
                                "'%s'\n", a, argv[i]);
                return 2;
            }
            if (strcmp(a, "--pause") == 0) {
                o->pause_every_ms = every;
                o->pause_ms = len;
            } else {
                o->stall_every_ms = every;
                o->stall_ms = len;
            }
        } else if (strcmp(a, "--fault") == 0 && has_val) {
            char ferr[400];
            if (marv_sim_faults_add(&o->faults, argv[++i], ferr, sizeof(ferr)) != 0) {
                fprintf(stderr, "marv_sim: --fault: %s\n", ferr);
                return 2;
            }
        } else if (strcmp(a, "--fault-seed") == 0 && has_val) {
            unsigned long long v;
            errno = 0;
            v = strtoull(argv[++i], &end, 10);
            if (errno != 0 || end == argv[i] || *end != '\0' || !isdigit((unsigned char)argv[i][0])) {
                fprintf(stderr, "marv_sim: --fault-seed: a non-negative integer: '%s'\n", argv[i]);
                return 2;
            }
            o->fault_seed = (uint64_t)v;
            o->have_fault_seed = 1;
        } else if (strcmp(a, "--rt-priority") == 0 && has_val) {
            errno = 0;
            o->rt_priority = strtol(argv[++i], &end, 10);
            if (errno != 0 || end == argv[i] || *end != '\0' ||
                o->rt_priority < MARV_RT_PRIO_MIN || o->rt_priority > MARV_RT_PRIO_MAX) {
                fprintf(stderr, "marv_sim: --rt-priority: an integer 1..99: '%s'\n", argv[i]);
                return 2;
            }
        } else if (strcmp(a, "--speed") == 0 && has_val) {
            errno = 0;
            o->speed = strtod(argv[++i], &end);
            if (errno != 0 || end == argv[i] || *end != '\0') {
                fprintf(stderr, "marv_sim: --speed: not a number: '%s'\n", argv[i]);
                return 2;
            }
            o->have_speed = 1;
        } else if (a[0] == '-') {
            fprintf(stderr, "marv_sim: unknown option or missing value: '%s'\n%s", a, usage);
            return 2;
        } else if (o->file == NULL) {
            o->file = a;
        } else {
            fprintf(stderr, "marv_sim: more than one scenario file given ('%s')\n", a);
            return 2;
        }
    }
    if (o->file == NULL) {
        fprintf(stderr, "marv_sim: no scenario file given\n%s", usage);
        return 2;
    }
    if (o->live && o->bus == NULL) {
        fprintf(stderr, "marv_sim live: --bus is required (vcan0, slcan:/dev/ttyX or pty)\n");
        return 2;
    }
    if (!o->live && (o->bus != NULL || o->lcm != NULL || o->duration > 0.0 ||
                     o->rt_priority > 0 || o->stall_ms > 0 || o->pause_ms > 0)) {
        fprintf(stderr, "marv_sim batch: --bus, --lcm, --duration, --sensor-stall, --pause "
                        "and --rt-priority are live-mode options\n");
        return 2;
    }
    if (o->live && o->log != NULL) {
        fprintf(stderr, "marv_sim live: no --log (run lcm-logger on the LCM traffic instead)\n");
        return 2;
    }
    return 0;
}

/* A pseudo-terminal pair for SLCAN: returns the master descriptor, prints the slave path. */
static int open_pty_master(void)
{
    int fd = posix_openpt(O_RDWR | O_NOCTTY);
    const char *slave;
    if (fd < 0 || grantpt(fd) != 0 || unlockpt(fd) != 0 || (slave = ptsname(fd)) == NULL) {
        fprintf(stderr, "marv_sim: cannot create a pseudo-terminal: %s\n", strerror(errno));
        if (fd >= 0) {
            close(fd);
        }
        return -1;
    }
    printf("PTY %s\n", slave);
    fflush(stdout);
    return fd;
}

/* Applies the command-line overrides to one case; returns 0 or 2 with a message. */
static int apply_overrides(const options *o, marv_sim_scenario *sc)
{
    char err[512];
    if (o->method != NULL) {
        if (marv_mission_apply_method(&sc->mission, o->method) != 0) {
            size_t n, k;
            const marv_mission_method_info *t = marv_mission_method_table(&n);
            fprintf(stderr, "marv_sim: --method: unknown method '%s' (one of:", o->method);
            for (k = 0; k < n; ++k) {
                fprintf(stderr, " %s", t[k].name);
            }
            fprintf(stderr, ")\n");
            return 2;
        }
    }
    if (o->have_speed) {
        sc->mission.speed_mps = o->speed;
    }
    {
        /* the command line's faults after the scenario's */
        int k;
        for (k = 0; k < o->faults.n; ++k) {
            if (sc->faults.n >= MARV_SIM_FAULTS_MAX) {
                fprintf(stderr, "marv_sim: --fault: too many faults (at most %d with the "
                                "scenario's)\n", MARV_SIM_FAULTS_MAX);
                return 2;
            }
            sc->faults.f[sc->faults.n++] = o->faults.f[k];
        }
        if (o->have_fault_seed) {
            sc->faults.seed = o->fault_seed;
        }
        if (marv_sim_faults_check(&sc->faults, o->live, sc->mission.vehicle.n_trailers, err,
                                  sizeof(err)) != 0) {
            fprintf(stderr, "marv_sim: %s\n", err);
            return 2;
        }
    }
    if (marv_sim_scenario_validate(sc, "", err, sizeof(err)) != 0) {
        fprintf(stderr, "%s\n", err);
        return 2;
    }
    if (sc->mission.speed_mps == 0.0) {
        fprintf(stderr, "scenario error: %s: speed_mps: must not be 0 for a path-following run\n",
                sc->mission.name);
        return 2;
    }
    return 0;
}

/* Peak resident memory of this process image (VmHWM of /proc/self/status, kB), or -1.
 * Unlike getrusage's ru_maxrss it does not include what the parent had before exec. */
static long vm_hwm_kib(void)
{
    char line[256];
    long kib = -1;
    FILE *f = fopen("/proc/self/status", "r");
    if (f == NULL) {
        return -1;
    }
    while (fgets(line, sizeof(line), f) != NULL) {
        if (strncmp(line, "VmHWM:", 6) == 0) {
            kib = strtol(line + 6, NULL, 10);
            break;
        }
    }
    fclose(f);
    return kib;
}

int main(int argc, char **argv)
{
    options o;
    marv_sim_scenario_set set;
    char err[1024], line[1024];
    static char json[4096];
    FILE *jf = NULL;
    size_t i, selected = 0;
    int rc, exit_code = 0;

    rc = parse_args(argc, argv, &o);
    if (rc != 0) {
        return rc == 1 ? 0 : rc;
    }
    rc = marv_sim_scenario_load_file(o.file, &set, err, sizeof(err));
    if (rc != 0) {
        fprintf(stderr, "%s\n", err);
        return 2;
    }
    for (i = 0; i < set.count; ++i) {
        int take = (o.index < 0 || (size_t)o.index == i) &&
                   (o.case_name == NULL || strcmp(o.case_name, set.cases[i].mission.name) == 0);
        if (take) {
            selected++;
        }
    }
    if (selected == 0) {
        fprintf(stderr, "marv_sim: no case selected in %s (%zu cases)\n", o.file, set.count);
        marv_sim_scenario_set_free(&set);
        return 2;
    }
    if ((o.log != NULL || o.live) && selected != 1) {
        fprintf(stderr, "marv_sim: %s needs exactly one case (select with --case or --index)\n",
                o.live ? "live mode" : "--log");
        marv_sim_scenario_set_free(&set);
        return 2;
    }
    if (o.json != NULL) {
        jf = fopen(o.json, "w");
        if (jf == NULL) {
            fprintf(stderr, "marv_sim: cannot write %s: %s\n", o.json, strerror(errno));
            marv_sim_scenario_set_free(&set);
            return 2;
        }
        if (selected > 1) {
            fputs("{\"cases\": [\n", jf);
        }
    }
    {
        size_t written = 0;
        for (i = 0; i < set.count; ++i) {
            marv_sim_scenario *sc = &set.cases[i];
            marv_sim_result res;
            marv_sim_observer obs;
            marv_sim_lcmlog *log = NULL;
            if (!((o.index < 0 || (size_t)o.index == i) &&
                  (o.case_name == NULL || strcmp(o.case_name, sc->mission.name) == 0))) {
                continue;
            }
            if (apply_overrides(&o, sc) != 0) {
                exit_code = 2;
                break;
            }
            if (o.log != NULL) {
                log = marv_sim_lcmlog_open(o.log, err, sizeof(err));
                if (log == NULL) {
                    fprintf(stderr, "marv_sim: %s\n", err);
                    exit_code = 2;
                    break;
                }
                marv_sim_lcmlog_observer(log, &obs);
            }
            if (o.live) {
                marv_sim_live_options lo;
                marv_sim_live_default_options(&lo);
                lo.lcm_url = o.lcm;
                lo.duration_s = o.duration;
                lo.stats_out = o.stats ? stderr : NULL;
                lo.stall_every_ms = o.stall_every_ms;
                lo.stall_ms = o.stall_ms;
                lo.pause_every_ms = o.pause_every_ms;
                lo.pause_ms = o.pause_ms;
                if (o.rt_priority > 0) {
                    if (marv_linux_realtime((int)o.rt_priority, err, sizeof(err)) != 0) {
                        fprintf(stderr, "marv_sim: --rt-priority: %s\n", err);
                        exit_code = 1;
                        break;
                    }
                    fprintf(stderr, "marv_sim: running as SCHED_FIFO priority %ld, memory "
                                    "locked\n", o.rt_priority);
                }
                if (strcmp(o.bus, "pty") == 0) {
                    lo.pty_fd = open_pty_master();
                    if (lo.pty_fd < 0) {
                        exit_code = 1;
                        break;
                    }
                } else {
                    lo.bus = o.bus;
                }
                rc = marv_sim_live_run(sc, &lo, &res, err, sizeof(err));
            } else {
                rc = marv_sim_batch_run(sc, log != NULL ? &obs : NULL, &res, err, sizeof(err));
            }
            if (log != NULL && marv_sim_lcmlog_close(log) < 0) {
                fprintf(stderr, "marv_sim: writing the log %s failed\n", o.log);
                exit_code = 1;
            }
            if (rc != 0) {
                fprintf(stderr, "marv_sim: %s: %s\n", sc->mission.name, err);
                /* a bus that cannot be opened (missing, down, not CAN) is a usage problem, as a bad
                 * scenario: found before anything ran */
                exit_code = (rc == MARV_SIM_BATCH_E_CONFIG ||
                             (o.live && rc == MARV_SIM_LIVE_E_BUS_OPEN)) ? 2 : 1;
                break;
            }
            marv_sim_result_json(&res, json, sizeof(json));
            if (o.jsonl) {
                printf("%s\n", json);
                fflush(stdout);
            } else if (!o.quiet) {
                marv_sim_result_summary(&res, line, sizeof(line));
                printf("%s\n", line);
            }
            if (jf != NULL) {
                fprintf(jf, "%s%s", written ? ",\n" : "", json);
            }
            written++;
        }
    }
    if (jf != NULL) {
        fputs(selected > 1 ? "\n]}\n" : "\n", jf);
        if (fclose(jf) != 0) {
            fprintf(stderr, "marv_sim: writing %s failed\n", o.json);
            exit_code = exit_code ? exit_code : 1;
        }
    }
    marv_sim_scenario_set_free(&set);
    if (o.memory) {
        fprintf(stderr, "{\"vm_hwm_kib\": %ld}\n", vm_hwm_kib());
    }
    return exit_code;
}
