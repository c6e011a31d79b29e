/* marv_bench: performance figures of the batch simulator and the controller step, as JSON.
 *
 *   marv_bench SCENARIO.json [--repeat N]
 *
 * - batch: wall time of whole batch runs of the scenario's first case (in process, no start-up
 *   cost), median over N repeats, and the real-time factor sim_time / wall;
 * - step: the cost of one marv_controller_step() on this host, median and p99 in ns over every
 *   step of one run (timed individually with CLOCK_MONOTONIC; the clock read costs ~20 ns and
 *   is included);
 * - maxrss_kib: the peak resident memory of this process (one batch worker's footprint).
 * Figures, not pass/fail: `tools/marv bench` prints and stores them.
 */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>

#include "marv/marv_math.h"
#include "marv_sim/batch.h"

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int cmp_d(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    marv_sim_scenario_set set;
    marv_sim_result res;
    char err[1024];
    double walls[64], median_wall;
    int repeat = 9, i;
    struct rusage ru;

    if (argc < 2 || strcmp(argv[1], "--help") == 0) {
        fprintf(argc < 2 ? stderr : stdout, "usage: marv_bench SCENARIO.json [--repeat N]\n");
        return argc < 2 ? 2 : 0;
    }
    if (argc == 4 && strcmp(argv[2], "--repeat") == 0) {
        repeat = atoi(argv[3]);
        if (repeat < 1 || repeat > 64) {
            fprintf(stderr, "marv_bench: --repeat must be 1..64\n");
            return 2;
        }
    } else if (argc != 2) {
        fprintf(stderr, "usage: marv_bench SCENARIO.json [--repeat N]\n");
        return 2;
    }
    if (marv_sim_scenario_load_file(argv[1], &set, err, sizeof(err)) != 0) {
        fprintf(stderr, "%s\n", err);
        return 2;
    }

    /* 1. whole batch runs */
    for (i = 0; i < repeat; ++i) {
        double t0 = now_s();
        if (marv_sim_batch_run(&set.cases[0], NULL, &res, err, sizeof(err)) != 0) {
            fprintf(stderr, "marv_bench: %s\n", err);
            marv_sim_scenario_set_free(&set);
            return 1;
        }
        walls[i] = now_s() - t0;
    }
    qsort(walls, (size_t)repeat, sizeof(double), cmp_d);
    median_wall = walls[repeat / 2];

    /* 2. the controller step alone: replay a straight reversing chain on the scenario's
     *    controller configuration, timing each step */
    {
        marv_mission_params mp;
        marv_controller_config cfg;
        marv_controller ctrl;
        marv_controller_outputs out;
        marv_controller_inputs in;
        marv_pose tr;
        marv_real g[MARV_MAX_TRAILERS + 1];
        const int steps = 20000;
        double *ns = malloc(sizeof(double) * (size_t)steps);
        double x = 2.0, y = -1.0;
        int k;
        if (ns == NULL || marv_sim_mission_config(&set.cases[0], &mp, &cfg, err, sizeof(err)) != 0) {
            fprintf(stderr, "marv_bench: %s\n", ns == NULL ? "out of memory" : err);
            free(ns);
            marv_sim_scenario_set_free(&set);
            return 1;
        }
        for (k = 0; k <= MARV_MAX_TRAILERS; ++k) {
            g[k] = marv_from_double(0.0);
        }
        tr.x = marv_from_double(x);
        tr.y = marv_from_double(y);
        tr.psi = marv_from_double(1.5707964);
        if (marv_controller_init(&ctrl, &cfg, 0u, &tr, g, NULL, NULL) != 0 ||
            marv_controller_start(&ctrl) != 0) {
            fprintf(stderr, "marv_bench: controller init failed\n");
            free(ns);
            marv_sim_scenario_set_free(&set);
            return 1;
        }
        memset(&in, 0, sizeof(in));
        in.ideal = 1;
        for (k = 0; k < steps; ++k) {
            double t0, t1;
            /* a gently curving, plausible motion so every branch of the step runs */
            in.x0 = marv_from_double(x + 0.3 * (double)k * 0.01);
            in.y0 = marv_from_double(y + 0.1 * (double)(k % 200) * 0.01);
            in.psi0 = marv_from_double(1.5707964 + 0.2 * ((k / 50) % 2 ? 1.0 : -1.0));
            in.u0 = marv_from_double(-0.3);
            in.w0 = marv_from_double(0.1);
            in.gamma[1] = marv_from_double(0.05);
            in.gamma[2] = marv_from_double(-0.04);
            t0 = now_s();
            marv_controller_step(&ctrl, (uint32_t)(k + 1) * cfg.period_ms, &in, &out);
            t1 = now_s();
            ns[k] = (t1 - t0) * 1e9;
            if (out.mode != MARV_MODE_FOLLOWING) {
                /* restart when a guard tripped: keep timing the full step */
                marv_controller_init(&ctrl, &cfg, (uint32_t)(k + 1) * cfg.period_ms, &tr, g, NULL,
                                     NULL);
                marv_controller_start(&ctrl);
            }
        }
        qsort(ns, (size_t)steps, sizeof(double), cmp_d);
        getrusage(RUSAGE_SELF, &ru);
        printf("{\"scenario\": \"%s\", \"sim_time_s\": %.3f, \"rk4_dt_s\": %g, \"repeats\": %d, "
               "\"batch_wall_s_median\": %.6f, \"batch_wall_s_min\": %.6f, "
               "\"realtime_factor\": %.1f, \"step_ns_median\": %.1f, \"step_ns_p99\": %.1f, "
               "\"step_count\": %d, \"maxrss_kib\": %ld}\n",
               set.cases[0].mission.name, res.sim_time_s, set.cases[0].rk4_dt_s, repeat, median_wall,
               walls[0], res.sim_time_s / median_wall, ns[steps / 2], ns[(steps * 99) / 100],
               steps, ru.ru_maxrss);
        free(ns);
    }
    marv_sim_scenario_set_free(&set);
    return 0;
}
