/* Unit tests of marv_kinematic: eqs. (15)-(20), the point-velocity identity, exponential
 * convergence onto a straight path, the hand-down to the tractor, and parameter validation.
 * Expected values come from independent double-precision formulas written here. */
#include <check.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>

#include "marv/marv_kinematic.h"

#include "test_util.h"

#define PI_D 3.14159265358979323846


static marv_kin_params paper(void)
{
    marv_kin_params p;
    ck_assert_int_eq(marv_kin_default_params(&p), MARV_OK);
    return p;
}

static marv_kin_input mk_in(double xc, double yc, double psi, double xd, double yd, double xdd,
                            double ydd)
{
    marv_kin_input in;
    in.xc = (marv_real)xc;
    in.yc = (marv_real)yc;
    in.psi_N = (marv_real)psi;
    in.xd = (marv_real)xd;
    in.yd = (marv_real)yd;
    in.xd_dot = (marv_real)xdd;
    in.yd_dot = (marv_real)ydd;
    return in;
}

START_TEST(test_defaults_and_validation)
{
    marv_kin_params p = paper();
    const float bad[] = {0.0f, -0.5f, NAN, INFINITY};
    int i;
    ck_assert_float_eq_tol(p.K1, 0.8, 1e-7);
    ck_assert_float_eq_tol(p.K2, 0.8, 1e-7);
    ck_assert_float_eq_tol(p.b, 0.20, 1e-7);
    ck_assert_float_eq_tol(p.alpha, PI_D, 1e-6);
    ck_assert_int_eq(marv_kin_validate(&p), MARV_OK);
    ck_assert_int_eq(marv_kin_validate(NULL), MARV_E_NULL);
    ck_assert_int_eq(marv_kin_default_params(NULL), MARV_E_NULL);
    for (i = 0; i < 4; ++i) {
        p = paper(); p.K1 = bad[i];
        ck_assert_int_eq(marv_kin_validate(&p), -301);
        p = paper(); p.K2 = bad[i];
        ck_assert_int_eq(marv_kin_validate(&p), -302);
        p = paper(); p.b = bad[i];
        ck_assert_int_eq(marv_kin_validate(&p), -303);
    }
    p = paper(); p.b = 0.0005f;
    ck_assert_int_eq(marv_kin_validate(&p), MARV_KIN_E_B);
    p = paper(); p.alpha = NAN;
    ck_assert_int_eq(marv_kin_validate(&p), -304);
    p = paper(); p.alpha = INFINITY;
    ck_assert_int_eq(marv_kin_validate(&p), -304);
    /* alpha at / near +-90 deg: b cos(alpha) ~ 0 */
    p = paper(); p.alpha = (marv_real)(PI_D / 2);
    ck_assert_int_eq(marv_kin_validate(&p), -305);
    p = paper(); p.alpha = (marv_real)(-PI_D / 2 + 0.01);
    ck_assert_int_eq(marv_kin_validate(&p), MARV_KIN_E_ALPHA_SINGULAR);
    p = paper(); p.alpha = (marv_real)(3 * PI_D / 2);
    ck_assert_int_eq(marv_kin_validate(&p), MARV_KIN_E_ALPHA_SINGULAR);
    p = paper(); p.alpha = (marv_real)(PI_D / 2 + 0.1); /* 5.7 deg away: accepted */
    ck_assert_int_eq(marv_kin_validate(&p), MARV_OK);
    p = paper(); p.alpha = 0.0f;
    ck_assert_int_eq(marv_kin_validate(&p), MARV_OK);
}
END_TEST

START_TEST(test_law_rejects)
{
    marv_kin_params p = paper();
    marv_kin_input in = mk_in(0.1, 0.2, 0.3, 1.0, 1.0, 0.1, 0.1);
    marv_kin_output out;
    p.alpha = (marv_real)(PI_D / 2);
    ck_assert_int_eq(marv_kin_law(&p, &in, &out), MARV_KIN_E_ALPHA_SINGULAR);
    ck_assert_float_eq(out.u_N_ref, 0.0f);
    ck_assert_float_eq(out.w_N_ref, 0.0f);
    p = paper();
    in.yd = NAN;
    ck_assert_int_eq(marv_kin_law(&p, &in, &out), MARV_E_NONFINITE);
    ck_assert_float_eq(out.u_N_ref, 0.0f);
    ck_assert_float_eq(out.w_N_ref, 0.0f);
    ck_assert_float_eq(out.Vx, 0.0f);
    in = mk_in(0.1, 0.2, INFINITY, 1.0, 1.0, 0.1, 0.1);
    ck_assert_int_eq(marv_kin_law(&p, &in, &out), MARV_E_NONFINITE);
    in = mk_in(0.1, 0.2, 0.3, 1.0, 1.0, 0.1, -INFINITY);
    ck_assert_int_eq(marv_kin_law(&p, &in, &out), MARV_E_NONFINITE);
    ck_assert_int_eq(marv_kin_law(NULL, &in, &out), MARV_E_NULL);
    ck_assert_int_eq(marv_kin_law(&p, NULL, &out), MARV_E_NULL);
    ck_assert_int_eq(marv_kin_law(&p, &in, NULL), MARV_E_NULL);
}
END_TEST

/* The paper's equations (16)-(20) written out in double. */
static void law_double(double K1, double K2, double b, double alpha, double xc, double yc,
                       double psi, double xd, double yd, double xdd, double ydd, double *u,
                       double *w, double *vx, double *vy)
{
    const double Vx = xdd + K1 * tanh(K2 * (xd - xc));                            /* (16) */
    const double Vy = ydd + K1 * tanh(K2 * (yd - yc));                            /* (17) */
    const double Vp = -Vx * sin(psi) / (b * cos(alpha)) + Vy * cos(psi) / (b * cos(alpha)); /* (18) */
    *u = Vx * cos(psi) + Vy * sin(psi) + Vp * b * sin(alpha);                     /* (19) */
    *w = Vp;                                                                      /* (20) */
    *vx = Vx;
    *vy = Vy;
}

START_TEST(test_law_by_hand)
{
    marv_kin_params p = paper();
    marv_kin_output out;
    marv_kin_input in;
    double u, w, vx, vy;

    /* psi = 0, alpha = pi, errors (0.1, -0.2), desired velocity (-0.35, 0.05):
     * Vx = -0.35 + 0.8 tanh(0.08) = -0.35 + 0.8 * 0.0798298 = -0.2861362
     * Vy =  0.05 + 0.8 tanh(-0.16) = 0.05 - 0.8 * 0.1586485 = -0.0769188
     * Vpsi = Vy cos 0 / (0.2 cos pi) = 0.0769188 / 0.2 = 0.384594
     * u = Vx (sin pi = 0), w = Vpsi */
    in = mk_in(0.0, 0.0, 0.0, 0.1, -0.2, -0.35, 0.05);
    ck_assert_int_eq(marv_kin_law(&p, &in, &out), MARV_OK);
    ck_assert_float_eq_tol(out.Vx, -0.35 + 0.8 * tanh(0.08), 1e-6);
    ck_assert_float_eq_tol(out.Vx, -0.2861362, 1e-6);
    ck_assert_float_eq_tol(out.Vy, -0.0769188, 1e-6);
    ck_assert_float_eq_tol(out.Vpsi, 0.384594, 5e-6);
    ck_assert_float_eq_tol(out.u_N_ref, -0.2861362, 1e-6);
    ck_assert_float_eq(out.w_N_ref, out.Vpsi); /* eq. (20) */

    /* psi = 90 deg, alpha = pi, on the path, desired velocity (0, -0.35) (backing along -y):
     * Vx = 0, Vy = -0.35; Vpsi = -0 + (-0.35)(0)/(-0.2) = 0; u = Vy sin 90 = -0.35 */
    in = mk_in(1.0, 2.0, PI_D / 2, 1.0, 2.0, 0.0, -0.35);
    ck_assert_int_eq(marv_kin_law(&p, &in, &out), MARV_OK);
    ck_assert_float_eq_tol(out.u_N_ref, -0.35, 1e-6);
    ck_assert_float_eq_tol(out.w_N_ref, 0.0, 1e-6);

    /* generic state, alpha = pi, against the double formulas */
    law_double(0.8, 0.8, 0.2, PI_D, 0.3, -0.4, 0.5236, -0.2, 0.7, -0.3, 0.2, &u, &w, &vx, &vy);
    in = mk_in(0.3, -0.4, 0.5236, -0.2, 0.7, -0.3, 0.2);
    ck_assert_int_eq(marv_kin_law(&p, &in, &out), MARV_OK);
    ck_assert_float_eq_tol(out.Vx, vx, 1e-6);
    ck_assert_float_eq_tol(out.Vy, vy, 1e-6);
    ck_assert_float_eq_tol(out.u_N_ref, u, 1e-5);
    ck_assert_float_eq_tol(out.w_N_ref, w, 1e-5);

    /* alpha = 0.6 rad, other gains, saturating error (tanh ~ 1) */
    p.K1 = 0.5f;
    p.K2 = 2.0f;
    p.b = 0.3f;
    p.alpha = 0.6f;
    law_double(0.5, 2.0, 0.3, 0.6, 0.0, 0.0, -2.0, 10.0, -10.0, 0.1, 0.0, &u, &w, &vx, &vy);
    in = mk_in(0.0, 0.0, -2.0, 10.0, -10.0, 0.1, 0.0);
    ck_assert_int_eq(marv_kin_law(&p, &in, &out), MARV_OK);
    ck_assert_float_eq_tol(out.Vx, 0.6, 1e-6);  /* 0.1 + 0.5 tanh(20) */
    ck_assert_float_eq_tol(out.Vy, -0.5, 1e-6); /* 0.5 tanh(-20) */
    ck_assert_float_eq_tol(out.u_N_ref, u, 1e-5);
    ck_assert_float_eq_tol(out.w_N_ref, w, 1e-5);
}
END_TEST

/* The point velocity produced by (u_N_ref, w_N_ref) equals (Vx, Vy) exactly:
 * eq. (7) with v = 0, a = b: xdot = u cos psi - b w sin(alpha + psi),
 * ydot = u sin psi + b w cos(alpha + psi); for alpha = pi: u cos psi + b w sin psi,
 * u sin psi - b w cos psi. */
START_TEST(test_point_velocity_identity)
{
    int k;
    lcg_seed(4242u);
    for (k = 0; k < 5000; ++k) {
        marv_kin_params p = paper();
        marv_kin_output out;
        marv_kin_input in;
        double u, w, xdot, ydot, scale;
        const int rear = (k % 2 == 0);
        p.K1 = (marv_real)lcg_range(0.1, 2.0);
        p.K2 = (marv_real)lcg_range(0.1, 2.0);
        p.b = (marv_real)lcg_range(0.05, 1.0);
        if (!rear) {
            do {
                p.alpha = (marv_real)lcg_range(-PI_D, PI_D);
            } while (fabs(cos(p.alpha)) < 0.2);
        }
        in = mk_in(lcg_range(-3, 3), lcg_range(-3, 3), lcg_range(-PI_D, PI_D), lcg_range(-3, 3),
                   lcg_range(-3, 3), lcg_range(-0.5, 0.5), lcg_range(-0.5, 0.5));
        ck_assert_int_eq(marv_kin_law(&p, &in, &out), MARV_OK);
        u = out.u_N_ref;
        w = out.w_N_ref;
        if (rear) {
            xdot = u * cos(in.psi_N) + p.b * w * sin(in.psi_N);
            ydot = u * sin(in.psi_N) - p.b * w * cos(in.psi_N);
        } else {
            xdot = u * cos(in.psi_N) - p.b * w * sin(p.alpha + in.psi_N);
            ydot = u * sin(in.psi_N) + p.b * w * cos(p.alpha + in.psi_N);
        }
        scale = 1.0 + fabs(out.Vx) + fabs(out.Vy);
        ck_assert_double_le(fabs(xdot - out.Vx), 1e-5 * scale);
        ck_assert_double_le(fabs(ydot - out.Vy), 1e-5 * scale);
    }
}
END_TEST

/* Last trailer as a unicycle; control point at its rear (alpha = pi). Continuous-time law
 * evaluated inside each RK4 stage. State s = (x_N, y_N, psi_N). */
typedef struct sim_ctx {
    marv_kin_params p;
    double theta; /* path direction */
    double v;     /* signed speed along the path */
    double x0, y0;
} sim_ctx;

static void rhs(const sim_ctx *c, double t, const double s[3], double ds[3])
{
    marv_kin_output out;
    const double xc = s[0] - c->p.b * cos(s[2]);
    const double yc = s[1] - c->p.b * sin(s[2]);
    const marv_kin_input in = mk_in(xc, yc, s[2], c->x0 + c->v * t * cos(c->theta),
                                    c->y0 + c->v * t * sin(c->theta), c->v * cos(c->theta),
                                    c->v * sin(c->theta));
    ck_assert_int_eq(marv_kin_law(&c->p, &in, &out), MARV_OK);
    ds[0] = out.u_N_ref * cos(s[2]);
    ds[1] = out.u_N_ref * sin(s[2]);
    ds[2] = out.w_N_ref;
}

static void rk4(const sim_ctx *c, double t, double h, double s[3])
{
    double k1[3], k2[3], k3[3], k4[3], tmp[3];
    int i;
    rhs(c, t, s, k1);
    for (i = 0; i < 3; ++i) tmp[i] = s[i] + 0.5 * h * k1[i];
    rhs(c, t + 0.5 * h, tmp, k2);
    for (i = 0; i < 3; ++i) tmp[i] = s[i] + 0.5 * h * k2[i];
    rhs(c, t + 0.5 * h, tmp, k3);
    for (i = 0; i < 3; ++i) tmp[i] = s[i] + h * k3[i];
    rhs(c, t + h, tmp, k4);
    for (i = 0; i < 3; ++i) s[i] += h / 6.0 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
}

static void run_line(double theta, double e_along0, double e_cross0, double psi_off)
{
    sim_ctx c;
    double s[3];
    const double h = 0.002;
    double t = 0.0, ea1 = 0, ec1 = 0, ea5 = 0, ec5 = 0;
    int k;
    c.p = paper();
    c.theta = theta;
    c.v = -0.35; /* backward: the rear control point leads */
    c.x0 = 1.0;
    c.y0 = -0.5;
    /* initial control point = desired + errors in the path frame; trailer heading along the
     * path (+psi_off), axle b ahead of the control point */
    {
        const double xc = c.x0 + e_along0 * cos(theta) - e_cross0 * sin(theta);
        const double yc = c.y0 + e_along0 * sin(theta) + e_cross0 * cos(theta);
        s[2] = theta + psi_off;
        s[0] = xc + c.p.b * cos(s[2]);
        s[1] = yc + c.p.b * sin(s[2]);
    }
    for (k = 0; k < 2500; ++k) { /* 5 s */
        rk4(&c, t, h, s);
        t += h;
        if (k == 499 || k == 2499) {
            const double ex = s[0] - c.p.b * cos(s[2]) - (c.x0 + c.v * t * cos(theta));
            const double ey = s[1] - c.p.b * sin(s[2]) - (c.y0 + c.v * t * sin(theta));
            const double ea = ex * cos(theta) + ey * sin(theta);
            const double ec = -ex * sin(theta) + ey * cos(theta);
            if (k == 499) { ea1 = ea; ec1 = ec; } else { ea5 = ea; ec5 = ec; }
        }
    }
    /* tanh ~ linear for |K2 e| < 0.02, so each error obeys e_dot = -K1 K2 e: e(t) = e0 exp(-0.64 t) */
    {
        const double rate_expected = 0.8 * 0.8;
        if (e_cross0 != 0.0) {
            const double rate = log(ec1 / ec5) / 4.0;
            ck_assert_double_le(fabs(rate - rate_expected) / rate_expected, 0.01);
            ck_assert_double_le(fabs(ec1 - e_cross0 * exp(-rate_expected * 1.0)),
                                0.03 * fabs(e_cross0));
        }
        if (e_along0 != 0.0) {
            const double rate = log(ea1 / ea5) / 4.0;
            ck_assert_double_le(fabs(rate - rate_expected) / rate_expected, 0.01);
        }
    }
    /* internal dynamics: heading settles on the path direction when backing */
    ck_assert_double_le(fabs(remainder(s[2] - theta, 2 * PI_D)), 0.01);
}

START_TEST(test_converges_to_line_x)
{
    run_line(0.0, 0.01, 0.02, 0.0);
}
END_TEST

START_TEST(test_converges_to_line_oblique)
{
    run_line(0.7, -0.015, 0.01, 0.1);
    run_line(-2.5, 0.0, -0.02, -0.05);
}
END_TEST

START_TEST(test_to_tractor)
{
    marv_chain_params c;
    marv_real g[MARV_MAX_TRAILERS + 1] = {0};
    marv_real u0 = 9.0f, w0 = 9.0f;
    marv_chain_vel all;
    ck_assert_int_eq(marv_chain_default_params(&c), MARV_OK);
    /* straight chain: u0 = uN, w0 = wN (L2/Lh1)(L1/Lh0) = 0.1 * 0.455/0.28 * 0.455/0.30
     * = 0.2464583333 */
    ck_assert_int_eq(marv_kin_to_tractor(&c, g, -0.35f, 0.1f, &u0, &w0, &all), MARV_OK);
    ck_assert_float_eq_tol(u0, -0.35, 1e-6);
    ck_assert_float_eq_tol(w0, 0.2464583333, 1e-6);
    ck_assert_float_eq_tol(all.w[1], -0.1625, 1e-6);
    /* gamma = 30, -20 deg: the paper's (8)-(11) in double */
    {
        const double g1 = 30.0 * PI_D / 180.0, g2 = -20.0 * PI_D / 180.0;
        const double u2 = -0.35, w2 = 0.3;
        const double u1 = u2 * cos(g2) + w2 * 0.455 * sin(g2);
        const double w1 = (u2 * sin(g2) - w2 * 0.455 * cos(g2)) / 0.28;
        const double eu0 = u1 * cos(g1) + w1 * 0.455 * sin(g1);
        const double ew0 = (u1 * sin(g1) - w1 * 0.455 * cos(g1)) / 0.30;
        g[1] = (marv_real)g1;
        g[2] = (marv_real)g2;
        ck_assert_int_eq(marv_kin_to_tractor(&c, g, (marv_real)u2, (marv_real)w2, &u0, &w0, NULL),
                         MARV_OK);
        ck_assert_float_eq_tol(u0, eu0, 1e-6);
        ck_assert_float_eq_tol(w0, ew0, 1e-6);
    }
    /* errors: outputs zeroed, chain code passed through */
    c.Lh[1] = 0.0f;
    ck_assert_int_eq(marv_kin_to_tractor(&c, g, -0.35f, 0.1f, &u0, &w0, &all),
                     MARV_CHAIN_E_LH_ONAXLE(1));
    ck_assert_float_eq(u0, 0.0f);
    ck_assert_float_eq(w0, 0.0f);
    ck_assert_float_eq(all.u[2], 0.0f);
    c.Lh[1] = 0.28f;
    ck_assert_int_eq(marv_kin_to_tractor(&c, g, NAN, 0.1f, &u0, &w0, NULL), MARV_E_NONFINITE);
    ck_assert_float_eq(u0, 0.0f);
    ck_assert_int_eq(marv_kin_to_tractor(&c, g, 0.1f, 0.1f, NULL, &w0, NULL), MARV_E_NULL);
    ck_assert_int_eq(marv_kin_to_tractor(NULL, g, 0.1f, 0.1f, &u0, &w0, NULL), MARV_E_NULL);
}
END_TEST

static Suite *kin_suite(void)
{
    Suite *s = suite_create("marv_kinematic");
    TCase *tp = tcase_create("params");
    TCase *tl = tcase_create("law");
    TCase *tc = tcase_create("closed_loop");
    tcase_add_test(tp, test_defaults_and_validation);
    tcase_add_test(tp, test_law_rejects);
    tcase_add_test(tl, test_law_by_hand);
    tcase_add_test(tl, test_point_velocity_identity);
    tcase_add_test(tl, test_to_tractor);
    tcase_add_test(tc, test_converges_to_line_x);
    tcase_add_test(tc, test_converges_to_line_oblique);
    suite_add_tcase(s, tp);
    suite_add_tcase(s, tl);
    suite_add_tcase(s, tc);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(kin_suite());
    int failed;
    srunner_run_all(sr, CK_NORMAL);
    failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}
