/* Closed-loop and interface tests of the complete controller (marv_controller).
 *
 * The plant here is the test's own double-precision model, written from the paper and not from
 * the firmware: eq. (12) for the tractor dynamics with eq. (13) parameters, unicycle kinematics,
 * and the off-axle trailer kinematics gamma_i' = w_{i-1} - w_i with
 * w_i = (u_{i-1} sin g_i - w_{i-1} Lh_{i-1} cos g_i) / L_i, u_i = u_{i-1} cos g_i + w_{i-1} Lh sin g_i.
 */
#include <check.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "marv/marv_controller.h"
#include "marv/marv_protocol.h"

#define N_TR 2
static const double TH[6] = {0.23882, 0.23938, 0.0038418, 0.9435, -0.007849, 0.92249};
static const double LEN[3] = {0.0, 0.455, 0.455}; /* L1, L2 */
static const double LH[2] = {0.30, 0.28};         /* L0, L1_0 */
static const double B = 0.20;

typedef struct {
    double x0, y0, psi0, u0, w0, g[N_TR + 1];
    uint32_t now; /* controller clock, ms */
} plant;

static void plant_deriv(const plant *s, double uref, double wref, plant *d)
{
    double u = s->u0, w = s->w0;
    int i;
    memset(d, 0, sizeof(*d));
    d->x0 = u * cos(s->psi0);
    d->y0 = u * sin(s->psi0);
    d->psi0 = w;
    d->u0 = TH[2] / TH[0] * w * w - TH[3] / TH[0] * u + uref / TH[0];
    d->w0 = -TH[4] / TH[1] * u * w - TH[5] / TH[1] * w + wref / TH[1];
    for (i = 1; i <= N_TR; ++i) {
        double gi = s->g[i];
        double wi = (u * sin(gi) - w * LH[i - 1] * cos(gi)) / LEN[i];
        double ui = u * cos(gi) + w * LH[i - 1] * sin(gi);
        d->g[i] = w - wi;
        u = ui;
        w = wi;
    }
}

static void plant_step(plant *s, double uref, double wref, double dt)
{
    plant d;
    int i;
    plant_deriv(s, uref, wref, &d);
    s->x0 += dt * d.x0;
    s->y0 += dt * d.y0;
    s->psi0 += dt * d.psi0;
    s->u0 += dt * d.u0;
    s->w0 += dt * d.w0;
    for (i = 1; i <= N_TR; ++i) {
        s->g[i] += dt * d.g[i];
    }
}

/* Rear control point of the plant (eqs 1-4). */
static void plant_control_point(const plant *s, double *xc, double *yc, double *psiN)
{
    double x = s->x0, y = s->y0, psi = s->psi0;
    int i;
    for (i = 1; i <= N_TR; ++i) {
        double pi_ = psi - s->g[i];
        x = x - LH[i - 1] * cos(psi) - LEN[i] * cos(pi_);
        y = y - LH[i - 1] * sin(psi) - LEN[i] * sin(pi_);
        psi = pi_;
    }
    *xc = x - B * cos(psi);
    *yc = y - B * sin(psi);
    *psiN = psi;
}

static void ideal_inputs(const plant *s, marv_controller_inputs *in)
{
    int i;
    memset(in, 0, sizeof(*in));
    in->ideal = 1;
    in->x0 = (float)s->x0;
    in->y0 = (float)s->y0;
    in->psi0 = (float)s->psi0;
    in->u0 = (float)s->u0;
    in->w0 = (float)s->w0;
    for (i = 1; i <= N_TR; ++i) {
        in->gamma[i] = (float)s->g[i];
    }
}

static double wrap(double a)
{
    return atan2(sin(a), cos(a));
}

/* Runs `seconds` of closed loop at 10 Hz with a 1 ms plant; returns max |gamma| seen. */
static double run(marv_controller *c, plant *s, double seconds, marv_controller_outputs *last)
{
    double gmax = 0.0;
    int k, j, i;
    const int steps = (int)(seconds * 10.0 + 0.5);
    for (k = 0; k < steps; ++k) {
        marv_controller_inputs in;
        ideal_inputs(s, &in);
        s->now += 100u;
        marv_controller_step(c, s->now, &in, last);
        for (j = 0; j < 100; ++j) {
            double u = last->enable ? last->u0_cmd : 0.0;
            double w = last->enable ? last->w0_cmd : 0.0;
            plant_step(s, u, w, 0.001);
        }
        for (i = 1; i <= N_TR; ++i) {
            if (fabs(s->g[i]) > gmax) {
                gmax = fabs(s->g[i]);
            }
        }
    }
    return gmax;
}

static void start_on_line(marv_controller *c, marv_controller_config *cfg, plant *s, double offset)
{
    marv_pose tr;
    float g[N_TR + 1] = {0.0f, 0.0f, 0.0f};
    /* Line through the origin with direction -x (T = -x); speed -0.35 makes the control point
     * travel along speed * T = +x, and the chain faces -x (heading pi) so it reverses.
     * Tractor placed so that the control point starts at (0, offset). */
    memset(s, 0, sizeof(*s));
    s->psi0 = M_PI;
    s->x0 = -(LH[0] + LEN[1] + LH[1] + LEN[2] + B);
    s->y0 = offset;
    ck_assert_int_eq(marv_path_init_line(&cfg->path, 0.0f, 0.0f, -1.0f, 0.0f), MARV_OK);
    tr.x = (float)s->x0;
    tr.y = (float)s->y0;
    tr.psi = (float)s->psi0;
    ck_assert_int_eq(marv_controller_init(c, cfg, 0u, &tr, g, NULL, NULL), MARV_OK);
    ck_assert_int_eq(marv_controller_start(c), MARV_OK);
}

START_TEST(test_reverse_straight_line_converges)
{
    marv_controller c;
    marv_controller_config cfg;
    marv_controller_outputs out;
    plant s;
    double xc, yc, psiN, gmax;
    ck_assert_int_eq(marv_controller_default_config(&cfg), MARV_OK);
    start_on_line(&c, &cfg, &s, 0.3);
    plant_control_point(&s, &xc, &yc, &psiN);
    ck_assert(fabs(xc) < 1e-9 && fabs(yc - 0.3) < 1e-9);

    gmax = run(&c, &s, 40.0, &out);
    plant_control_point(&s, &xc, &yc, &psiN);
    ck_assert_int_eq(out.mode, MARV_MODE_FOLLOWING);
    ck_assert(gmax < M_PI / 2.0);
    /* converged onto the line, reversing: the control point advanced along +x at ~0.35 m/s */
    ck_assert_msg(fabs(yc) < 0.01, "final cross-track %g", yc);
    ck_assert_msg(fabs(out.cross_track_m) < 0.01f, "reported cross-track %g", out.cross_track_m);
    ck_assert_msg(xc > 0.35 * 40.0 * 0.8, "progress %g", xc);
    ck_assert(out.u0_cmd < 0.0f); /* the tractor reverses */
    ck_assert(fabs(s.g[1]) < 0.02 && fabs(s.g[2]) < 0.02);
    /* steady state on the line: gains back at nominal */
    ck_assert_float_eq_tol(out.gains.K1, 0.8f, 1e-6f);
    ck_assert_float_eq_tol(out.gains.ku, 4.0f, 1e-6f);
}
END_TEST

START_TEST(test_reverse_circle_follows)
{
    /* Circle r = 3 m, counter-clockwise (T = +y at (3, 0)); speed -0.35 makes the control point
     * travel clockwise (-y at (3, 0)); the chain starts on it facing +y so that it reverses. */
    marv_controller c;
    marv_controller_config cfg;
    marv_controller_outputs out;
    marv_pose tr;
    float g[N_TR + 1] = {0.0f, 0.0f, 0.0f};
    plant s;
    double xc, yc, psiN, gmax, r;
    ck_assert_int_eq(marv_controller_default_config(&cfg), MARV_OK);
    ck_assert_int_eq(marv_path_init_circle(&cfg.path, 3.0f), MARV_OK);
    memset(&s, 0, sizeof(s));
    s.psi0 = M_PI / 2.0;
    s.x0 = 3.0;
    s.y0 = LH[0] + LEN[1] + LH[1] + LEN[2] + B;
    tr.x = (float)s.x0;
    tr.y = (float)s.y0;
    tr.psi = (float)s.psi0;
    ck_assert_int_eq(marv_controller_init(&c, &cfg, 0u, &tr, g, NULL, NULL), MARV_OK);
    ck_assert_int_eq(marv_controller_start(&c), MARV_OK);
    gmax = run(&c, &s, 60.0, &out);
    plant_control_point(&s, &xc, &yc, &psiN);
    r = sqrt(xc * xc + yc * yc);
    ck_assert(gmax < M_PI / 2.0);
    ck_assert_msg(fabs(r - 3.0) < 0.05, "radius %g", r);
    /* arc length travelled ~ 0.35 m/s * 60 s = 21 m (over one lap of 18.85 m), towards
     * decreasing parameter: negative progress */
    ck_assert_msg(out.progress_m < -18.0f && out.progress_m > -22.0f, "progress %g", out.progress_m);
}
END_TEST

/* drive = REVERSE with a POSITIVE speed: the line runs along +x (T = +x), so speed * T = +x;
 * the chain faces -x and must reverse, exactly as in start_on_line() where T = -x and the
 * speed is negative (the desired velocity +0.35 x is the same). */
START_TEST(test_reverse_drive_with_positive_speed)
{
    marv_controller c, ref;
    marv_controller_config cfg, cfg_ref;
    marv_controller_outputs out, out_ref;
    marv_pose tr;
    float g[N_TR + 1] = {0.0f, 0.0f, 0.0f};
    plant s, s_ref;
    double xc, yc, psiN;
    ck_assert_int_eq(marv_controller_default_config(&cfg), MARV_OK);
    cfg.speed_mps = 0.35f;
    cfg.drive = MARV_DRIVE_REVERSE;
    memset(&s, 0, sizeof(s));
    s.psi0 = M_PI;
    s.x0 = -(LH[0] + LEN[1] + LH[1] + LEN[2] + B);
    s.y0 = 0.3;
    ck_assert_int_eq(marv_path_init_line(&cfg.path, 0.0f, 0.0f, 1.0f, 0.0f), MARV_OK);
    tr.x = (float)s.x0;
    tr.y = (float)s.y0;
    tr.psi = (float)s.psi0;
    ck_assert_int_eq(marv_controller_init(&c, &cfg, 0u, &tr, g, NULL, NULL), MARV_OK);
    ck_assert_int_eq(marv_controller_start(&c), MARV_OK);

    /* the first step already commands the tractor backwards */
    run(&c, &s, 0.1, &out);
    ck_assert_msg(out.u0_cmd < 0.0f, "u0 %g", (double)out.u0_cmd);
    run(&c, &s, 39.9, &out);
    plant_control_point(&s, &xc, &yc, &psiN);
    ck_assert_int_eq(out.mode, MARV_MODE_FOLLOWING);
    ck_assert(out.u0_cmd < 0.0f);
    /* the rear control point travelled towards increasing parameter (+x) and converged */
    ck_assert_msg(xc > 0.35 * 40.0 * 0.8, "progress %g", xc);
    ck_assert_msg(out.progress_m > 0.35f * 40.0f * 0.8f, "progress %g", (double)out.progress_m);
    ck_assert_msg(fabs(yc) < 0.01, "final cross-track %g", yc);

    /* the same motion as AUTO with a negative speed on the opposite parameterisation */
    ck_assert_int_eq(marv_controller_default_config(&cfg_ref), MARV_OK);
    start_on_line(&ref, &cfg_ref, &s_ref, 0.3);
    run(&ref, &s_ref, 40.0, &out_ref);
    ck_assert_double_eq_tol(s.x0, s_ref.x0, 1e-9);
    ck_assert_double_eq_tol(s.y0, s_ref.y0, 1e-9);
    ck_assert_double_eq_tol(s.g[2], s_ref.g[2], 1e-9);
    ck_assert_float_eq(out.u0_cmd, out_ref.u0_cmd);
    ck_assert_float_eq(out.progress_m, -out_ref.progress_m);
}
END_TEST

/* A polyline backed from its first waypoint: the control point starts exactly on it (the end
 * of the path behind the motion), so the controller must not hold it there; at the last
 * waypoint it holds. Polyline (0,0) -> (6,0), speed +0.35, drive REVERSE, the chain facing -x. */
START_TEST(test_polyline_from_its_first_waypoint)
{
    marv_controller c;
    marv_controller_config cfg;
    marv_controller_outputs out;
    marv_pose tr;
    float g[N_TR + 1] = {0.0f, 0.0f, 0.0f};
    const float px[2] = {0.0f, 6.0f}, py[2] = {0.0f, 0.0f};
    plant s;
    double xc, yc, psiN;
    ck_assert_int_eq(marv_controller_default_config(&cfg), MARV_OK);
    cfg.speed_mps = 0.35f;
    cfg.drive = MARV_DRIVE_REVERSE;
    ck_assert_int_eq(marv_path_init_polyline(&cfg.path, px, py, 2u), MARV_OK);
    memset(&s, 0, sizeof(s));
    s.psi0 = M_PI;
    s.x0 = -(LH[0] + LEN[1] + LH[1] + LEN[2] + B);
    tr.x = (float)s.x0;
    tr.y = (float)s.y0;
    tr.psi = (float)s.psi0;
    ck_assert_int_eq(marv_controller_init(&c, &cfg, 0u, &tr, g, NULL, NULL), MARV_OK);
    ck_assert_int_eq(marv_controller_start(&c), MARV_OK);
    run(&c, &s, 0.1, &out);
    ck_assert_float_eq_tol(out.xc, 0.0f, 1e-5f); /* on the first waypoint */
    ck_assert_msg(out.u0_cmd < -0.01f, "u0 %g: held at the start", (double)out.u0_cmd);
    run(&c, &s, 9.9, &out);
    plant_control_point(&s, &xc, &yc, &psiN);
    ck_assert_msg(xc > 0.35 * 10.0 * 0.8, "x %g", xc);
    /* 6 m at 0.35 m/s: at the last waypoint after ~17 s, and held there */
    run(&c, &s, 20.0, &out);
    plant_control_point(&s, &xc, &yc, &psiN);
    ck_assert_msg(fabs(xc - 6.0) < 0.05, "x %g", xc);
    ck_assert_msg(fabs(out.u0_cmd) < 0.02f, "u0 %g at the end", (double)out.u0_cmd);
}
END_TEST

/* drive = FORWARD with a NEGATIVE speed: the tractor pulls the chain along -x (line T = +x,
 * speed * T = -x); the control point is b AHEAD of the last axle (alpha = 0). Aligned on the
 * line: pulling, the chain's internal dynamics are not those of the reversing case the gains
 * were tuned for (an offset start is not followed), so this checks the direction of motion. */
START_TEST(test_forward_drive_with_negative_speed)
{
    marv_controller c;
    marv_controller_config cfg;
    marv_controller_outputs out;
    marv_pose tr;
    float g[N_TR + 1] = {0.0f, 0.0f, 0.0f};
    plant s;
    double gmax;
    ck_assert_int_eq(marv_controller_default_config(&cfg), MARV_OK);
    cfg.speed_mps = -0.35f;
    cfg.drive = MARV_DRIVE_FORWARD;
    ck_assert_int_eq(marv_path_init_line(&cfg.path, 0.0f, 0.0f, 1.0f, 0.0f), MARV_OK);
    memset(&s, 0, sizeof(s));
    s.psi0 = M_PI; /* facing -x, the trailers behind it at larger x */
    s.x0 = -(LH[0] + LEN[1] + LH[1] + LEN[2] - B); /* the forward point at x = 0 */
    tr.x = (float)s.x0;
    tr.y = (float)s.y0;
    tr.psi = (float)s.psi0;
    ck_assert_int_eq(marv_controller_init(&c, &cfg, 0u, &tr, g, NULL, NULL), MARV_OK);
    ck_assert_int_eq(marv_controller_start(&c), MARV_OK);
    run(&c, &s, 0.1, &out);
    ck_assert_msg(out.u0_cmd > 0.0f, "u0 %g", (double)out.u0_cmd);
    ck_assert_float_eq_tol(out.xc, 0.0f, 1e-5f); /* b ahead of the last axle */
    gmax = run(&c, &s, 9.9, &out);
    ck_assert_int_eq(out.mode, MARV_MODE_FOLLOWING);
    ck_assert(out.u0_cmd > 0.0f);
    ck_assert_msg(gmax < 0.02, "gmax %g", gmax); /* stays straight within ~1 deg */
    /* the forward point travelled towards decreasing parameter (-x): 0.35 m/s for ~10 s */
    ck_assert_msg(out.xc < -0.35f * 10.0f * 0.8f, "x %g", (double)out.xc);
    ck_assert_msg(out.progress_m < -0.35f * 10.0f * 0.8f, "progress %g", (double)out.progress_m);
    ck_assert_float_eq_tol(out.xc, out.progress_m, 1e-3f);
}
END_TEST

START_TEST(test_fixed_method_keeps_nominal_gains)
{
    marv_controller c;
    marv_controller_config cfg;
    marv_controller_outputs out;
    plant s;
    ck_assert_int_eq(marv_controller_default_config(&cfg), MARV_OK);
    cfg.gains.method = MARV_GAINS_FIXED;
    start_on_line(&c, &cfg, &s, 1.0); /* a large offset makes a sharp turn */
    run(&c, &s, 2.0, &out);
    ck_assert_float_eq(out.gains.K1, 0.8f);
    ck_assert_float_eq(out.gains.ku, 4.0f);
    ck_assert_float_eq(out.gains.kw, 4.0f);
}
END_TEST

START_TEST(test_stop_then_done)
{
    marv_controller c;
    marv_controller_config cfg;
    marv_controller_outputs out;
    plant s;
    ck_assert_int_eq(marv_controller_default_config(&cfg), MARV_OK);
    start_on_line(&c, &cfg, &s, 0.0);
    run(&c, &s, 5.0, &out);
    ck_assert(fabs(s.u0) > 0.2);
    marv_controller_request_stop(&c);
    run(&c, &s, 0.1, &out);
    ck_assert_msg(out.mode == MARV_MODE_STOPPING, "mode %d faults 0x%x", out.mode, out.faults);
    ck_assert_float_eq(out.u0_cmd, 0.0f);
    ck_assert_float_eq(out.v_left_mps, 0.0f);
    ck_assert_int_eq(out.enable, 1);
    /* eq. (12) with zero command decays u0 with time constant theta1/theta4 = 0.25 s */
    run(&c, &s, 5.0, &out);
    ck_assert_int_eq(out.mode, MARV_MODE_DONE);
    ck_assert_int_eq(out.enable, 0);
}
END_TEST

START_TEST(test_jackknife_guard_stops)
{
    /* Start with gamma_1 = 89.5 deg, opening: the supervisor must trip and zero the command. */
    marv_controller c;
    marv_controller_config cfg;
    marv_controller_outputs out;
    marv_controller_inputs in;
    plant s;
    ck_assert_int_eq(marv_controller_default_config(&cfg), MARV_OK);
    start_on_line(&c, &cfg, &s, 0.0);
    s.g[1] = 91.0 * M_PI / 180.0;
    ideal_inputs(&s, &in);
    ck_assert_int_ne(marv_controller_step(&c, 100u, &in, &out), MARV_OK);
    ck_assert_int_eq(out.mode, MARV_MODE_FAULT);
    ck_assert(out.faults & MARV_FAULT_JACKKNIFE);
    ck_assert_int_eq(out.enable, 0);
    ck_assert_float_eq(out.v_left_mps, 0.0f);
    ck_assert_float_eq(out.v_right_mps, 0.0f);
}
END_TEST

START_TEST(test_nonfinite_input_faults)
{
    marv_controller c;
    marv_controller_config cfg;
    marv_controller_outputs out;
    marv_controller_inputs in;
    plant s;
    ck_assert_int_eq(marv_controller_default_config(&cfg), MARV_OK);
    start_on_line(&c, &cfg, &s, 0.0);
    ideal_inputs(&s, &in);
    in.w0 = NAN;
    ck_assert_int_ne(marv_controller_step(&c, 100u, &in, &out), MARV_OK);
    ck_assert_int_eq(out.mode, MARV_MODE_FAULT);
    ck_assert_int_eq(out.enable, 0);
    ck_assert(out.faults & MARV_FAULT_NONFINITE);
}
END_TEST

START_TEST(test_stale_encoder_inputs_fault)
{
    /* Encoder mode: wheel data arrives, hitch data never does -> stale hitch fault. */
    marv_controller c;
    marv_controller_config cfg;
    marv_controller_outputs out;
    marv_controller_inputs in;
    marv_pose tr = {0.0f, 0.0f, 0.0f};
    uint32_t ticks[2] = {100u, 200u};
    uint32_t hitch[N_TR + 1] = {0u, 0u, 0u};
    uint32_t now;
    ck_assert_int_eq(marv_controller_default_config(&cfg), MARV_OK);
    ck_assert_int_eq(marv_controller_init(&c, &cfg, 0u, &tr, NULL, ticks, hitch), MARV_OK);
    ck_assert_int_eq(marv_controller_start(&c), MARV_OK);
    memset(&in, 0, sizeof(in));
    in.have_hitch = 1;
    in.hitch_time_ms = 0u;
    in.have_wheel = 1;
    for (now = 100u; now <= 300u; now += 100u) {
        in.wheel_time_ms = now;
        in.left_ticks = 100u;
        in.right_ticks = 200u;
        ck_assert_int_eq(marv_controller_step(&c, now, &in, &out), MARV_OK);
        ck_assert_int_eq(out.mode, MARV_MODE_FOLLOWING);
        in.have_hitch = 0;
    }
    in.wheel_time_ms = 400u;
    ck_assert_int_ne(marv_controller_step(&c, 400u, &in, &out), MARV_OK);
    ck_assert_int_eq(out.mode, MARV_MODE_FAULT);
    ck_assert_uint_eq(out.faults, MARV_FAULT_STALE_HITCH);
}
END_TEST

/* The tractor turns on the spot (u0 = 0, w0 = 0.5 rad/s: each wheel 1032 ticks per 100 ms,
 * 125,038 ticks/m, track 0.33 m) from a straight chain; steps every 100 ms with encoder
 * inputs. With hitch counts from the test's own integration of the chain, nothing trips; with
 * the first hitch encoder stuck at its zero count, the residual of hitch 1 is the missing
 * motion: gamma_1' = w0 (1 + Lh0 cos g1 / L1) = 0.5 x (1 + 0.30 / 0.455) = 0.830 rad/s at
 * g1 = 0, summed with the forgetting factor 0.9 a step: 0.083 rad after one interval, 0.158 after
 * two, beyond the 0.15 rad limit: HITCH_IMPLAUSIBLE at the third step (the first one only
 * starts the residuals). */
static uint32_t spin_on_the_spot(int stuck, int steps, double *res_max)
{
    marv_controller c;
    marv_controller_config cfg;
    marv_controller_outputs out;
    marv_pose tr = {0.0f, 0.0f, 0.0f};
    uint32_t ticks[2] = {500000u, 500000u}, hitch[N_TR + 1] = {0u, 0u, 0u};
    plant s;
    uint32_t faults = 0u;
    int k, j, i;
    memset(&s, 0, sizeof(s));
    s.w0 = 0.5;
    *res_max = 0.0;
    ck_assert_int_eq(marv_controller_default_config(&cfg), MARV_OK);
    ck_assert_int_eq(marv_controller_init(&c, &cfg, 0u, &tr, NULL, ticks, hitch), MARV_OK);
    ck_assert_int_eq(marv_controller_start(&c), MARV_OK);
    for (k = 1; k <= steps; ++k) {
        marv_controller_inputs in;
        for (j = 0; j < 100; ++j) { /* the true chain over 100 ms, 1-ms Euler steps */
            plant d;
            plant_deriv(&s, 0.0, 0.0, &d);
            for (i = 1; i <= N_TR; ++i) {
                s.g[i] += 0.001 * d.g[i];
            }
        }
        memset(&in, 0, sizeof(in));
        in.have_wheel = in.have_hitch = 1;
        in.wheel_time_ms = in.hitch_time_ms = 100u * (uint32_t)k;
        in.left_ticks = 500000u - 1032u * (uint32_t)k;
        in.right_ticks = 500000u + 1032u * (uint32_t)k;
        for (i = 1; i <= N_TR; ++i) {
            const long cnt = lround(s.g[i] * 4096.0 / (2.0 * M_PI));
            in.hitch_counts[i] = (uint32_t)((cnt % 4096 + 4096) % 4096);
        }
        if (stuck) {
            in.hitch_counts[1] = 0u;
        }
        (void)marv_controller_step(&c, 100u * (uint32_t)k, &in, &out);
        for (i = 1; i <= N_TR; ++i) {
            if (fabs((double)c.res[i]) > *res_max) {
                *res_max = fabs((double)c.res[i]);
            }
        }
        if (k == 2) {
            ck_assert_double_eq_tol((double)c.res[1], stuck ? -0.083 : 0.0, 0.004);
        }
        if (stuck && k == 2) {
            ck_assert_uint_eq(out.faults, 0u);
        }
        faults |= out.faults;
        if (stuck && k == 3) {
            ck_assert_uint_eq(out.faults, MARV_FAULT_HITCH_IMPLAUSIBLE);
            ck_assert_int_eq(out.mode, MARV_MODE_FAULT);
            ck_assert_int_eq(out.enable, 0);
        }
    }
    return faults;
}

START_TEST(test_a_stuck_hitch_encoder_is_implausible)
{
    double res_max;
    /* healthy: one second of spinning (gamma_1 to ~45 deg), residuals within 0.01 rad */
    ck_assert_uint_eq(spin_on_the_spot(0, 10, &res_max), 0u);
    ck_assert_double_lt(res_max, 0.01);
    ck_assert_uint_eq(spin_on_the_spot(1, 3, &res_max), MARV_FAULT_HITCH_IMPLAUSIBLE);
}
END_TEST

START_TEST(test_trip_latches_a_fault_from_outside)
{
    marv_controller c;
    marv_controller_config cfg;
    marv_controller_outputs out;
    marv_controller_inputs in;
    plant s;
    ck_assert_int_eq(marv_controller_default_config(&cfg), MARV_OK);
    start_on_line(&c, &cfg, &s, 0.0);
    ideal_inputs(&s, &in);
    ck_assert_int_eq(marv_controller_step(&c, 100u, &in, &out), MARV_OK);
    ck_assert_int_eq(out.mode, MARV_MODE_FOLLOWING);
    ck_assert_int_eq(out.enable, 1);
    marv_controller_trip(&c, MARV_FAULT_INTERRUPTED);
    (void)marv_controller_step(&c, 200u, &in, &out);
    ck_assert_int_eq(out.mode, MARV_MODE_FAULT);
    ck_assert_uint_eq(out.faults, MARV_FAULT_INTERRUPTED);
    ck_assert_int_eq(out.enable, 0);
    ck_assert(out.v_left_mps == 0.0f && out.v_right_mps == 0.0f);
    marv_controller_trip(NULL, MARV_FAULT_INTERRUPTED); /* harmless */
}
END_TEST

START_TEST(test_deterministic)
{
    marv_controller c1, c2;
    marv_controller_config cfg;
    marv_controller_outputs o1, o2;
    plant s1, s2;
    ck_assert_int_eq(marv_controller_default_config(&cfg), MARV_OK);
    start_on_line(&c1, &cfg, &s1, 0.5);
    start_on_line(&c2, &cfg, &s2, 0.5);
    run(&c1, &s1, 10.0, &o1);
    run(&c2, &s2, 10.0, &o2);
    ck_assert(memcmp(&o1.u0_cmd, &o2.u0_cmd, sizeof(float)) == 0);
    ck_assert(memcmp(&o1.w0_cmd, &o2.w0_cmd, sizeof(float)) == 0);
    ck_assert(s1.x0 == s2.x0 && s1.g[2] == s2.g[2]);
}
END_TEST

START_TEST(test_invalid_config)
{
    marv_controller c;
    marv_controller_config cfg;
    marv_pose tr = {0.0f, 0.0f, 0.0f};
    ck_assert_int_eq(marv_controller_default_config(&cfg), MARV_OK);
    cfg.speed_mps = 0.0f;
    ck_assert_int_eq(marv_controller_init(&c, &cfg, 0u, &tr, NULL, NULL, NULL), MARV_CTRL_E_SPEED);
    marv_controller_default_config(&cfg);
    cfg.speed_mps = NAN;
    ck_assert_int_eq(marv_controller_init(&c, &cfg, 0u, &tr, NULL, NULL, NULL), MARV_CTRL_E_SPEED);
    marv_controller_default_config(&cfg);
    cfg.period_ms = 50u; /* dyn.dt and sup.period_ms still 100 ms */
    ck_assert_int_eq(marv_controller_init(&c, &cfg, 0u, &tr, NULL, NULL, NULL), MARV_CTRL_E_PERIOD);
    marv_controller_default_config(&cfg);
    cfg.path.type = MARV_PATH_NONE;
    ck_assert_int_eq(marv_controller_init(&c, &cfg, 0u, &tr, NULL, NULL, NULL), MARV_CTRL_E_PATH);
    marv_controller_default_config(&cfg);
    cfg.gains.n_trailers = 3;
    cfg.gains.psi_dot_threshold[3] = 0.2f;
    ck_assert_int_eq(marv_controller_init(&c, &cfg, 0u, &tr, NULL, NULL, NULL), MARV_CTRL_E_N);
    marv_controller_default_config(&cfg);
    cfg.use_dynamic = 2;
    ck_assert_int_eq(marv_controller_init(&c, &cfg, 0u, &tr, NULL, NULL, NULL), MARV_CTRL_E_USE_DYN);
    marv_controller_default_config(&cfg);
    cfg.gain_input = (marv_gain_input)3;
    ck_assert_int_eq(marv_controller_init(&c, &cfg, 0u, &tr, NULL, NULL, NULL),
                     MARV_CTRL_E_GAIN_INPUT);
    marv_controller_default_config(&cfg);
    cfg.drive = (marv_drive)3;
    ck_assert_int_eq(marv_controller_init(&c, &cfg, 0u, &tr, NULL, NULL, NULL), MARV_CTRL_E_DRIVE);
    marv_controller_default_config(&cfg);
    cfg.chain.Lh[0] = 0.0f; /* on-axle hitch: rejected by the chain model */
    ck_assert_int_lt(marv_controller_init(&c, &cfg, 0u, &tr, NULL, NULL, NULL), -99);
    marv_controller_default_config(&cfg);
    tr.x = INFINITY;
    ck_assert_int_eq(marv_controller_init(&c, &cfg, 0u, &tr, NULL, NULL, NULL), MARV_CTRL_E_START);
    ck_assert_int_eq(marv_controller_init(NULL, &cfg, 0u, &tr, NULL, NULL, NULL), MARV_E_NULL);
}
END_TEST

/* law BEST on the same line from 0.3 m off: it converges (tighter than the paper's law; the
 * 0.01 m bound is the paper law's test above), reversing the whole time (no recovery needed),
 * and the margin it reports is the limit minus the hitch angles it sees. */
START_TEST(test_best_law_converges_on_a_line)
{
    marv_controller c;
    marv_controller_config cfg;
    marv_controller_outputs out;
    plant s;
    double xc, yc, psiN, gmax;
    ck_assert_int_eq(marv_controller_default_config(&cfg), MARV_OK);
    cfg.law = MARV_LAW_BEST;
    start_on_line(&c, &cfg, &s, 0.3);
    gmax = run(&c, &s, 40.0, &out);
    plant_control_point(&s, &xc, &yc, &psiN);
    ck_assert_int_eq(out.mode, MARV_MODE_FOLLOWING);
    ck_assert(gmax < M_PI / 2.0);
    ck_assert_msg(fabs(yc) < 0.005, "final cross-track %g", yc);
    ck_assert_msg(xc > 0.35 * 40.0 * 0.8, "progress %g", xc);
    ck_assert_int_eq(out.best_mode, 0);
    ck_assert_uint_eq(c.best.recoveries, 0u);
    ck_assert(out.u0_cmd < 0.0f);
    ck_assert_double_eq_tol((double)out.best_speed_scale, 1.0, 1e-3);
    ck_assert_double_eq_tol((double)out.best_margin,
                            M_PI / 2.0 - fmax(fabs(s.g[1]), fabs(s.g[2])), 2.0 * M_PI / 180.0);
}
END_TEST

/* law BEST with the chain facing the wrong way (it would reverse away from the line): the
 * tractor first drives forward (a recovery), then the chain reverses onto the line; no hitch
 * reaches the limit on the way. The paper's law has no such mode. */
START_TEST(test_best_law_recovers_forward_when_facing_away)
{
    marv_controller c;
    marv_controller_config cfg;
    marv_controller_outputs out;
    marv_pose tr;
    float g[N_TR + 1] = {0.0f, 0.0f, 0.0f};
    plant s;
    double xc, yc, psiN, gmax = 0.0;
    int k, forward_seen = 0, driven_forward = 0;
    ck_assert_int_eq(marv_controller_default_config(&cfg), MARV_OK);
    cfg.law = MARV_LAW_BEST;
    /* the line of start_on_line (desired travel +x, chain must face -x) but the chain faces +x
     * with its control point on the line, 1.6 m behind the tractor */
    memset(&s, 0, sizeof(s));
    s.psi0 = 0.0;
    s.x0 = LH[0] + LEN[1] + LH[1] + LEN[2] + B;
    ck_assert_int_eq(marv_path_init_line(&cfg.path, 0.0f, 0.0f, -1.0f, 0.0f), MARV_OK);
    tr.x = (float)s.x0;
    tr.y = 0.0f;
    tr.psi = 0.0f;
    ck_assert_int_eq(marv_controller_init(&c, &cfg, 0u, &tr, g, NULL, NULL), MARV_OK);
    ck_assert_int_eq(marv_controller_start(&c), MARV_OK);
    for (k = 0; k < 90; ++k) {
        gmax = fmax(gmax, run(&c, &s, 1.0, &out));
        if (out.best_mode == 1) {
            forward_seen = 1;
            driven_forward |= out.u0_cmd > 0.0f;
        }
    }
    plant_control_point(&s, &xc, &yc, &psiN);
    ck_assert(forward_seen && driven_forward);
    ck_assert_uint_ge(c.best.recoveries, 1u);
    ck_assert_msg(gmax < M_PI / 2.0, "max hitch %g deg", gmax * 180.0 / M_PI);
    ck_assert_int_eq(out.best_mode, 0);
    ck_assert(out.u0_cmd < 0.0f);
    ck_assert_msg(fabs(yc) < 0.02, "final cross-track %g", yc);
    ck_assert_msg(fabs(wrap(psiN - M_PI)) < 0.05, "final heading %g", psiN);
}
END_TEST

START_TEST(test_best_law_rejected_when_unknown)
{
    marv_controller c;
    marv_controller_config cfg;
    marv_pose tr = {0.0f, 0.0f, 0.0f};
    ck_assert_int_eq(marv_controller_default_config(&cfg), MARV_OK);
    ck_assert_int_eq(cfg.law, MARV_LAW_PAPER);
    cfg.law = (marv_law)2;
    ck_assert_int_eq(marv_controller_init(&c, &cfg, 0u, &tr, NULL, NULL, NULL), MARV_CTRL_E_LAW);
    marv_controller_default_config(&cfg);
    cfg.law = MARV_LAW_BEST;
    cfg.best.k_theta = -1.0f;
    ck_assert_int_eq(marv_controller_init(&c, &cfg, 0u, &tr, NULL, NULL, NULL), MARV_BEST_E_PARAM);
}
END_TEST

START_TEST(test_step_before_init)
{
    marv_controller c;
    marv_controller_outputs out;
    marv_controller_inputs in;
    memset(&c, 0, sizeof(c));
    memset(&in, 0, sizeof(in));
    ck_assert_int_eq(marv_controller_step(&c, 0u, &in, &out), MARV_CTRL_E_NOT_INIT);
    ck_assert_int_eq(out.enable, 0);
    ck_assert_int_eq(marv_controller_step(NULL, 0u, &in, &out), MARV_E_NULL);
}
END_TEST

/* The whole receive path of the Linux port (frames -> checker -> sample time -> step) with a
 * receiver that stalls: the vehicle backs straight at 0.35 m/s (875.3 ticks per 20-ms frame at
 * 125,038 ticks/m), frames are sampled every 20 ms and processed 1 ms later, steps run 1 ms
 * after every fifth frame; from 480 to 599 ms the receiver is stalled, so frames 24..29 are
 * processed at 599, where the late step 5 runs, and step 6 follows at 601 with frame 30.
 * Returns the faults seen; *u_lo, *u_hi: the range of the estimated u0 over the steps. */
static uint32_t run_stalled_receiver(int counter_stamps, double *u_lo, double *u_hi)
{
    marv_controller c;
    marv_controller_config cfg;
    marv_controller_outputs out;
    marv_proto_checker chk;
    marv_proto_stamper st;
    marv_pose tr = {0.0f, 0.0f, 0.0f};
    uint32_t ticks[2], hitch[N_TR + 1] = {0u, 0u, 0u};
    uint32_t faults = 0u, frame = 0u, k;
    ck_assert_int_eq(marv_controller_default_config(&cfg), MARV_OK);
    ticks[0] = ticks[1] = 1000000u;
    ck_assert_int_eq(marv_controller_init(&c, &cfg, 0u, &tr, NULL, ticks, hitch), MARV_OK);
    ck_assert_int_eq(marv_controller_start(&c), MARV_OK);
    ck_assert_int_eq(marv_proto_checker_init_default(&chk, MARV_PROTO_ID_WHEEL_ODOM), MARV_OK);
    ck_assert_int_eq(marv_proto_stamper_init_default(&st, MARV_PROTO_ID_WHEEL_ODOM), MARV_OK);
    *u_lo = 1e9;
    *u_hi = -1e9;
    for (k = 1u; k <= 30u; ++k) {
        const uint32_t step_ms = (k == 5u) ? 599u : (k == 6u) ? 601u : 100u * k + 1u;
        marv_controller_inputs in;
        uint32_t stamp = 0u, last_ticks = 0u;
        int i;
        /* every frame sampled up to the step and processed before it */
        for (; 20u * frame + 1u <= step_ms; ++frame) {
            const uint32_t sample = 20u * frame;
            const uint32_t proc = (sample >= 480u && sample < 600u) ? 599u : sample + 1u;
            marv_msg_wheel_odom od;
            marv_can_frame f;
            if (proc > step_ms) {
                break;
            }
            memset(&od, 0, sizeof(od));
            last_ticks = 1000000u - (uint32_t)lround(875.3 * (double)frame);
            od.left_ticks = od.right_ticks = last_ticks & MARV_PROTO_TICKS_MASK;
            od.counter = (uint8_t)(frame & 15u);
            ck_assert_int_eq(marv_proto_pack_wheel_odom(&od, &f), MARV_OK);
            ck_assert_int_eq(marv_proto_checker_check(&chk, &f, proc), MARV_OK);
            stamp = counter_stamps ? marv_proto_stamper_update(&st, &f, proc) : proc;
        }
        memset(&in, 0, sizeof(in));
        in.have_wheel = in.have_hitch = 1;
        in.wheel_time_ms = in.hitch_time_ms = stamp;
        in.left_ticks = in.right_ticks = last_ticks;
        for (i = 1; i <= N_TR; ++i) {
            in.hitch_counts[i] = 0u;
        }
        (void)marv_controller_step(&c, step_ms, &in, &out);
        faults |= out.faults;
        {
            const double u = (double)marv_estimator_state(&c.est)->u0;
            *u_lo = u < *u_lo ? u : *u_lo;
            *u_hi = u > *u_hi ? u : *u_hi;
        }
    }
    return faults;
}

START_TEST(test_a_stalled_receiver_needs_sample_times_from_the_counter)
{
    double lo, hi;
    /* stamped by the time they were processed, frame 30 comes 2 ms after frame 29: a speed of
     * 3.5 m/s, an implausible input, and the controller stops the vehicle */
    ck_assert_uint_ne(run_stalled_receiver(0, &lo, &hi) & MARV_FAULT_RANGE, 0u);
    ck_assert_double_lt(lo, -2.0);
    /* on the counter's grid the same frames give 0.35 m/s within 0.05 m/s (the two frames
     * nearest the stall's end pull their stamps by 1 ms each), and no fault at all */
    ck_assert_uint_eq(run_stalled_receiver(1, &lo, &hi), MARV_FAULT_NONE);
    ck_assert_double_ge(lo, -0.40);
    ck_assert_double_le(hi, -0.30);
}
END_TEST

static Suite *controller_suite(void)
{
    Suite *su = suite_create("controller");
    TCase *tc = tcase_create("closed_loop");
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, test_reverse_straight_line_converges);
    tcase_add_test(tc, test_reverse_circle_follows);
    tcase_add_test(tc, test_reverse_drive_with_positive_speed);
    tcase_add_test(tc, test_forward_drive_with_negative_speed);
    tcase_add_test(tc, test_polyline_from_its_first_waypoint);
    tcase_add_test(tc, test_fixed_method_keeps_nominal_gains);
    tcase_add_test(tc, test_stop_then_done);
    tcase_add_test(tc, test_jackknife_guard_stops);
    tcase_add_test(tc, test_nonfinite_input_faults);
    tcase_add_test(tc, test_stale_encoder_inputs_fault);
    tcase_add_test(tc, test_deterministic);
    tcase_add_test(tc, test_a_stuck_hitch_encoder_is_implausible);
    tcase_add_test(tc, test_trip_latches_a_fault_from_outside);
    tcase_add_test(tc, test_invalid_config);
    tcase_add_test(tc, test_step_before_init);
    tcase_add_test(tc, test_best_law_converges_on_a_line);
    tcase_add_test(tc, test_best_law_recovers_forward_when_facing_away);
    tcase_add_test(tc, test_best_law_rejected_when_unknown);
    tcase_add_test(tc, test_a_stalled_receiver_needs_sample_times_from_the_counter);
    suite_add_tcase(su, tc);
    return su;
}

int main(void)
{
    SRunner *sr = srunner_create(controller_suite());
    int failed;
    srunner_run_all(sr, CK_NORMAL);
    failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}
