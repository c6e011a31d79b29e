/* marv_replay_record: runs the paper scenario in closed loop on the host and writes every 10 Hz
 * step's controller inputs and outputs as a C source of const tables (marv_replay_data.h), which
 * the Cortex-M replay image (firmware/port/cortex-m/src/replay_main.c) feeds to the same core
 * again and compares with.
 *
 * Scenario (the paper's): marv_controller_default_config() (lemniscate a = 2 m, speed -0.35 m/s,
 * two off-axle trailers, dynamic compensator and gain adjustment on, 100 ms period), ideal inputs,
 * the chain aligned (gamma = 0) with the control point at (2, 0), the start of the lemniscate,
 * and the last trailer's heading psi_2 along the path tangent T there (+90 deg): with the
 * desired point velocity speed * T of marv_controller.h and speed < 0, the reversing chain then
 * starts moving its rear control point along the path. (Under the earlier convention |speed| * T
 * the aligned heading was -90 deg; deriving it from the tangent keeps the recording valid
 * either way.) Tractor pose from marv_chain_tractor_from_control() with alpha = pi.
 * The recording is refused (exit 1) unless the controller stays in FOLLOWING for the whole run:
 * a jackknifed run would replay mostly zero outputs and prove little.
 *
 * Plant: this program's own double-precision model, written from the paper, not from the
 * firmware: eq. (12) with the eq. (13) parameters for the tractor dynamics, unicycle kinematics,
 * and the off-axle trailer kinematics
 *   w_i = (u_{i-1} sin g_i - w_{i-1} Lh_{i-1} cos g_i) / L_i,
 *   u_i = u_{i-1} cos g_i + w_{i-1} Lh_{i-1} sin g_i,   g_i' = w_{i-1} - w_i,
 * integrated with explicit Euler at 1 ms, the command held for the 100 ms period.
 *
 * Usage: marv_replay_record OUT.c [seconds]   (default 30 s = 300 steps)
 * Prints a one-line summary of the run (final cross-track error, max |gamma|) on stdout.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "marv/marv_controller.h"
#include "marv/marv_math.h"
#include "marv_replay_data.h"

#define N_TR 2
static const double TH[6] = {0.23882, 0.23938, 0.0038418, 0.9435, -0.007849, 0.92249};
static const double LEN[N_TR + 1] = {0.0, 0.455, 0.455}; /* L1, L2 */
static const double LH[N_TR] = {0.30, 0.28};             /* L0, L1_0 */
static const double PI = 3.14159265358979323846;

typedef struct {
    double x0, y0, psi0, u0, w0, g[N_TR + 1];
} plant;

static void plant_step(plant *s, double uref, double wref, double dt)
{
    double u = s->u0, w = s->w0, dg[N_TR + 1];
    const double du = TH[2] / TH[0] * w * w - TH[3] / TH[0] * u + uref / TH[0];
    const double dw = -TH[4] / TH[1] * u * w - TH[5] / TH[1] * w + wref / TH[1];
    const double dx = u * cos(s->psi0), dy = u * sin(s->psi0), dpsi = w;
    int i;
    for (i = 1; i <= N_TR; ++i) {
        const double gi = s->g[i];
        const double wi = (u * sin(gi) - w * LH[i - 1] * cos(gi)) / LEN[i];
        const double ui = u * cos(gi) + w * LH[i - 1] * sin(gi);
        dg[i] = w - wi;
        u = ui;
        w = wi;
    }
    s->x0 += dt * dx;
    s->y0 += dt * dy;
    s->psi0 += dt * dpsi;
    s->u0 += dt * du;
    s->w0 += dt * dw;
    for (i = 1; i <= N_TR; ++i) {
        s->g[i] += dt * dg[i];
    }
}

/* Exact C99 literal of a float: hexadecimal, with the f suffix. */
static void put_float(FILE *f, float v)
{
    if (v == 0.0f) {
        fputs(signbit(v) ? "-0.0f" : "0.0f", f);
    } else {
        fprintf(f, "%af", (double)v);
    }
}

static double wrap_pi(double a)
{
    return atan2(sin(a), cos(a));
}

int main(int argc, char **argv)
{
    marv_controller_config cfg;
    marv_controller *c;
    marv_pose tractor;
    marv_real g0[MARV_MAX_TRAILERS + 1];
    marv_real psi_n;
    marv_replay_input *rin;
    marv_replay_output *rout;
    plant s;
    double seconds = 30.0, gmax = 0.0, final_ct = 0.0, ct_max_late = 0.0;
    uint32_t now = 0u;
    int k, j, i, rc, steps, n_follow = 0, n_active = 0, n_sat = 0;
    FILE *f;

    if (argc < 2 || argc > 3) {
        fprintf(stderr, "usage: %s OUT.c [seconds]\n", argv[0]);
        return 2;
    }
    if (argc == 3) {
        seconds = atof(argv[2]);
        if (!(seconds > 0.0 && seconds <= 600.0)) {
            fprintf(stderr, "seconds must be in (0, 600]\n");
            return 2;
        }
    }
    steps = (int)(seconds * 10.0 + 0.5);
    c = calloc(1, sizeof(*c));
    rin = calloc((size_t)steps, sizeof(*rin));
    rout = calloc((size_t)steps, sizeof(*rout));
    if (c == NULL || rin == NULL || rout == NULL) {
        fprintf(stderr, "out of memory\n");
        return 2;
    }

    rc = marv_controller_default_config(&cfg);
    if (rc != MARV_OK || cfg.chain.n_trailers != N_TR) {
        fprintf(stderr, "default config: rc %d, %d trailers (recorder plant has %d)\n", rc,
                cfg.chain.n_trailers, N_TR);
        return 1;
    }
    memset(g0, 0, sizeof(g0));
    {
        marv_path_point pt;
        rc = marv_path_eval(&cfg.path, MARV_R(0.0), &pt);
        if (rc != MARV_OK) {
            fprintf(stderr, "marv_path_eval: %d\n", rc);
            return 1;
        }
        psi_n = marv_from_double(atan2(marv_to_double(pt.ty), marv_to_double(pt.tx)));
        rc = marv_chain_tractor_from_control(&cfg.chain, pt.x, pt.y, psi_n, g0,
                                             marv_lt(cfg.speed_mps, MARV_R(0.0)) ? MARV_PI : MARV_R(0.0),
                                             &tractor);
    }
    if (rc != MARV_OK) {
        fprintf(stderr, "marv_chain_tractor_from_control: %d\n", rc);
        return 1;
    }
    memset(&s, 0, sizeof(s));
    s.x0 = marv_to_double(tractor.x);
    s.y0 = marv_to_double(tractor.y);
    s.psi0 = marv_to_double(tractor.psi);
    rc = marv_controller_init(c, &cfg, now, &tractor, g0, NULL, NULL);
    if (rc == MARV_OK) {
        rc = marv_controller_start(c);
    }
    if (rc != MARV_OK) {
        fprintf(stderr, "controller init/start: %d\n", rc);
        return 1;
    }

    for (k = 0; k < steps; ++k) {
        marv_controller_inputs in;
        marv_controller_outputs out;
        marv_replay_input *ri = &rin[k];
        marv_replay_output *ro = &rout[k];
        memset(&in, 0, sizeof(in));
        now += cfg.period_ms;
        in.ideal = 1;
        /* the inputs as the tables hold them (float), and the core's scalar of those floats,
         * as the replay image converts them */
        ri->now_ms = now;
        ri->x0 = (float)s.x0;
        ri->y0 = (float)s.y0;
        ri->psi0 = (float)wrap_pi(s.psi0);
        ri->u0 = (float)s.u0;
        ri->w0 = (float)s.w0;
        memset(ri->gamma, 0, sizeof(ri->gamma));
        for (i = 1; i <= N_TR; ++i) {
            ri->gamma[i] = (float)s.g[i];
        }
        in.x0 = marv_from_float(ri->x0);
        in.y0 = marv_from_float(ri->y0);
        in.psi0 = marv_from_float(ri->psi0);
        in.u0 = marv_from_float(ri->u0);
        in.w0 = marv_from_float(ri->w0);
        for (i = 0; i <= MARV_MAX_TRAILERS; ++i) {
            in.gamma[i] = marv_from_float(ri->gamma[i]);
        }
        rc = marv_controller_step(c, now, &in, &out);

        ro->rc = rc;
        ro->mode = (uint32_t)out.mode;
        ro->faults = out.faults;
        ro->flags = (out.enable ? 1u : 0u) | (out.saturated ? 2u : 0u) |
                    (out.gains_active ? 4u : 0u);
        ro->f[MARV_RP_U0_CMD] = marv_to_float(out.u0_cmd);
        ro->f[MARV_RP_W0_CMD] = marv_to_float(out.w0_cmd);
        ro->f[MARV_RP_V_LEFT] = marv_to_float(out.v_left_mps);
        ro->f[MARV_RP_V_RIGHT] = marv_to_float(out.v_right_mps);
        ro->f[MARV_RP_K1] = marv_to_float(out.gains.K1);
        ro->f[MARV_RP_KU] = marv_to_float(out.gains.ku);
        ro->f[MARV_RP_KW] = marv_to_float(out.gains.kw);
        ro->f[MARV_RP_U0_REF_K] = marv_to_float(out.u0_ref_k);
        ro->f[MARV_RP_W0_REF_K] = marv_to_float(out.w0_ref_k);
        ro->f[MARV_RP_UN_REF] = marv_to_float(out.uN_ref);
        ro->f[MARV_RP_WN_REF] = marv_to_float(out.wN_ref);
        ro->f[MARV_RP_XC] = marv_to_float(out.xc);
        ro->f[MARV_RP_YC] = marv_to_float(out.yc);
        ro->f[MARV_RP_CROSS] = marv_to_float(out.cross_track_m);
        n_follow += out.mode == MARV_MODE_FOLLOWING;
        n_active += out.gains_active != 0;
        n_sat += out.saturated != 0;
        final_ct = marv_to_double(out.cross_track_m);
        if (k >= steps / 2 && fabs(final_ct) > ct_max_late) {
            ct_max_late = fabs(final_ct);
        }

        for (j = 0; j < (int)cfg.period_ms; ++j) {
            const double u = out.enable ? marv_to_double(out.u0_cmd) : 0.0;
            const double w = out.enable ? marv_to_double(out.w0_cmd) : 0.0;
            plant_step(&s, u, w, 0.001);
        }
        for (i = 1; i <= N_TR; ++i) {
            if (fabs(s.g[i]) > gmax) {
                gmax = fabs(s.g[i]);
            }
        }
    }

    if (n_follow != steps) {
        fprintf(stderr,
                "the scenario did not track: FOLLOWING in %d of %d steps, max |gamma| %.1f deg "
                "(start heading %.1f deg); refusing to record\n",
                n_follow, steps, gmax * 180.0 / PI, marv_to_double(psi_n) * 180.0 / PI);
        return 1;
    }
    f = fopen(argv[1], "w");
    if (f == NULL) {
        perror(argv[1]);
        return 1;
    }
    fprintf(f, "/* Generated by marv_replay_record (tests/cross/record_main.c); do not edit.\n"
               " * Paper scenario, %d steps of %u ms, ideal inputs, closed loop on the host. */\n",
            steps, (unsigned)cfg.period_ms);
    fprintf(f, "#include \"marv_replay_data.h\"\n\n");
    fprintf(f, "const marv_replay_header marv_replay_hdr = {%du, %du, 0u, ", steps,
            MARV_MAX_TRAILERS);
    put_float(f, marv_to_float(tractor.x));
    fputs(", ", f);
    put_float(f, marv_to_float(tractor.y));
    fputs(", ", f);
    put_float(f, marv_to_float(tractor.psi));
    fputs(", {", f);
    for (i = 0; i <= MARV_MAX_TRAILERS; ++i) {
        put_float(f, marv_to_float(g0[i]));
        fputs(i < MARV_MAX_TRAILERS ? ", " : "}", f);
    }
    fprintf(f, ", %uu};\n\n", (unsigned)sizeof(marv_controller));
    fprintf(f, "const marv_replay_input marv_replay_in[%d] = {\n", steps);
    for (k = 0; k < steps; ++k) {
        const marv_replay_input *ri = &rin[k];
        fprintf(f, "    {%uu, ", (unsigned)ri->now_ms);
        put_float(f, ri->x0);
        fputs(", ", f);
        put_float(f, ri->y0);
        fputs(", ", f);
        put_float(f, ri->psi0);
        fputs(", ", f);
        put_float(f, ri->u0);
        fputs(", ", f);
        put_float(f, ri->w0);
        fputs(", {", f);
        for (i = 0; i <= MARV_MAX_TRAILERS; ++i) {
            put_float(f, ri->gamma[i]);
            fputs(i < MARV_MAX_TRAILERS ? ", " : "}},\n", f);
        }
    }
    fprintf(f, "};\n\nconst marv_replay_output marv_replay_out[%d] = {\n", steps);
    for (k = 0; k < steps; ++k) {
        const marv_replay_output *ro = &rout[k];
        fprintf(f, "    {%d, %uu, 0x%xu, %uu, {", (int)ro->rc, (unsigned)ro->mode,
                (unsigned)ro->faults, (unsigned)ro->flags);
        for (i = 0; i < MARV_RP_NF; ++i) {
            put_float(f, ro->f[i]);
            fputs(i + 1 < MARV_RP_NF ? ", " : "}},\n", f);
        }
    }
    fputs("};\n", f);
    if (fclose(f) != 0) {
        perror(argv[1]);
        return 1;
    }
    printf("start: control point (2, 0), psi_N %.1f deg; ", marv_to_double(psi_n) * 180.0 / PI);
    printf("recorded %d steps: following %d, gains adjusted %d, saturated %d, max |gamma| %.1f deg,"
           " max |cross-track| over the 2nd half %.3f m, final %.4f m\n",
           steps, n_follow, n_active, n_sat, gmax * 180.0 / PI, ct_max_late, final_ct);
    free(c);
    free(rin);
    free(rout);
    return 0;
}
