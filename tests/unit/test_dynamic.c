/* Unit tests of marv_dynamic: eqs. (21)-(25) by hand, exact inversion of the model eq. (12),
 * exponential decay of the velocity error in closed loop with eq. (12) integrated here,
 * the reference-derivative state and the optional low-pass, and parameter validation. */
#include <check.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>

#include "marv/marv_dynamic.h"

#include "test_util.h"

/* eq. (13), written again here (not taken from the module) */
#define T1 0.23882
#define T2 0.23938
#define T3 0.0038418
#define T4 0.9435
#define T5 (-0.007849)
#define T6 0.92249


static marv_dyn_params paper(void)
{
    marv_dyn_params p;
    ck_assert_int_eq(marv_dyn_default_params(&p), MARV_OK);
    return p;
}

/* eq. (12): the tractor's dynamic model */
static void model(double u, double w, double uref, double wref, double *udot, double *wdot)
{
    *udot = T3 / T1 * w * w - T4 / T1 * u + uref / T1;
    *wdot = -T5 / T2 * u * w - T6 / T2 * w + wref / T2;
}

START_TEST(test_defaults_and_validation)
{
    marv_dyn_params p = paper();
    const float bad[] = {0.0f, -1.0f, NAN, INFINITY};
    int i;
    ck_assert_float_eq_tol(p.theta1, T1, 1e-7);
    ck_assert_float_eq_tol(p.theta2, T2, 1e-7);
    ck_assert_float_eq_tol(p.theta3, T3, 1e-9);
    ck_assert_float_eq_tol(p.theta4, T4, 1e-7);
    ck_assert_float_eq_tol(p.theta5, T5, 1e-9);
    ck_assert_float_eq_tol(p.theta6, T6, 1e-7);
    ck_assert_float_eq_tol(p.ku, 4.0, 0.0 + 1e-9);
    ck_assert_float_eq_tol(p.kw, 4.0, 1e-9);
    ck_assert_float_eq_tol(p.dt, 0.1, 1e-8);
    ck_assert_float_eq(p.deriv_tau, 0.0f);
    ck_assert_int_eq(marv_dyn_validate(&p), MARV_OK);
    ck_assert_int_eq(marv_dyn_validate(NULL), MARV_E_NULL);
    ck_assert_int_eq(marv_dyn_default_params(NULL), MARV_E_NULL);
    for (i = 0; i < 4; ++i) {
        p = paper(); p.theta1 = bad[i];
        ck_assert_int_eq(marv_dyn_validate(&p), -321);
        p = paper(); p.theta2 = bad[i];
        ck_assert_int_eq(marv_dyn_validate(&p), -322);
        p = paper(); p.ku = bad[i];
        ck_assert_int_eq(marv_dyn_validate(&p), -327);
        p = paper(); p.kw = bad[i];
        ck_assert_int_eq(marv_dyn_validate(&p), -328);
        p = paper(); p.dt = bad[i];
        ck_assert_int_eq(marv_dyn_validate(&p), -329);
    }
    /* theta3..6 may be zero or negative, only finiteness is required */
    p = paper(); p.theta3 = NAN;
    ck_assert_int_eq(marv_dyn_validate(&p), -323);
    p = paper(); p.theta4 = INFINITY;
    ck_assert_int_eq(marv_dyn_validate(&p), -324);
    p = paper(); p.theta5 = NAN;
    ck_assert_int_eq(marv_dyn_validate(&p), -325);
    p = paper(); p.theta6 = -INFINITY;
    ck_assert_int_eq(marv_dyn_validate(&p), -326);
    p = paper(); p.theta3 = 0.0f; p.theta4 = -0.1f; p.theta5 = 0.0f;
    ck_assert_int_eq(marv_dyn_validate(&p), MARV_OK);
    p = paper(); p.deriv_tau = -0.01f;
    ck_assert_int_eq(marv_dyn_validate(&p), -330);
    p = paper(); p.deriv_tau = NAN;
    ck_assert_int_eq(marv_dyn_validate(&p), MARV_DYN_E_TAU);
    p = paper(); p.deriv_tau = 0.5f;
    ck_assert_int_eq(marv_dyn_validate(&p), MARV_OK);
}
END_TEST

START_TEST(test_init_and_step_errors)
{
    marv_dyn d;
    marv_dyn_params p = paper();
    marv_dyn_output o;
    p.dt = 0.0f;
    ck_assert_int_eq(marv_dyn_init(&d, &p), MARV_DYN_E_DT);
    ck_assert_int_eq(marv_dyn_step(&d, 0.1f, 0.1f, 0.0f, 0.0f, 4.0f, 4.0f, &o), -331);
    ck_assert_float_eq(o.u0_ref, 0.0f);
    ck_assert_int_eq(marv_dyn_init(&d, NULL), MARV_E_NULL);
    ck_assert_int_eq(marv_dyn_init(NULL, &p), MARV_E_NULL);
    p = paper();
    ck_assert_int_eq(marv_dyn_init(&d, &p), MARV_OK);
    ck_assert_int_eq(marv_dyn_step(&d, 0.1f, 0.1f, 0.0f, 0.0f, 0.0f, 4.0f, &o), MARV_DYN_E_KU);
    ck_assert_int_eq(marv_dyn_step(&d, 0.1f, 0.1f, 0.0f, 0.0f, 4.0f, NAN, &o), MARV_DYN_E_KW);
    ck_assert_int_eq(marv_dyn_step(&d, 0.1f, 0.1f, 0.0f, 0.0f, -4.0f, 4.0f, &o), MARV_DYN_E_KU);
    ck_assert_int_eq(marv_dyn_step(&d, NAN, 0.1f, 0.0f, 0.0f, 4.0f, 4.0f, &o), MARV_E_NONFINITE);
    ck_assert_float_eq(o.u0_ref, 0.0f);
    ck_assert_float_eq(o.w0_ref, 0.0f);
    ck_assert_int_eq(marv_dyn_step(&d, 0.1f, 0.1f, INFINITY, 0.0f, 4.0f, 4.0f, &o),
                     MARV_E_NONFINITE);
    ck_assert_float_eq(o.u0_ref, 0.0f);
    ck_assert_int_eq(marv_dyn_step(NULL, 0.1f, 0.1f, 0.0f, 0.0f, 4.0f, 4.0f, &o), MARV_E_NULL);
    ck_assert_int_eq(marv_dyn_step(&d, 0.1f, 0.1f, 0.0f, 0.0f, 4.0f, 4.0f, NULL), MARV_E_NULL);
    /* the failed steps did not prime the derivative: next step still has derivative 0 */
    ck_assert_int_eq(marv_dyn_step(&d, 0.1f, 0.1f, 0.0f, 0.0f, 4.0f, 4.0f, &o), MARV_OK);
    ck_assert_float_eq(o.du_ref, 0.0f);
    marv_dyn_reset(NULL); /* no crash */
}
END_TEST

START_TEST(test_law_by_hand)
{
    marv_dyn_params p = paper();
    marv_dyn_output o;
    /* u_ref = 0.3, w_ref = 0.5, u0 = 0.2, w0 = 0.4, derivatives 0, ku = kw = 4:
     * delta1 = 4 (0.1) = 0.4; delta2 = 4 (0.1) = 0.4
     * u0_ref = 0.23882*0.4 - 0.0038418*0.16 + 0.9435*0.2 = 0.095528 - 0.000614688 + 0.1887
     *        = 0.283613312
     * w0_ref = 0.23938*0.4 - 0.007849*0.2*0.4 + 0.92249*0.4 = 0.095752 - 0.00062792 + 0.368996
     *        = 0.46412008 */
    ck_assert_int_eq(marv_dyn_law(&p, 0.0f, 0.0f, 0.3f, 0.5f, 0.2f, 0.4f, 4.0f, 4.0f, &o), MARV_OK);
    ck_assert_float_eq_tol(o.delta1, 0.4, 1e-6);
    ck_assert_float_eq_tol(o.delta2, 0.4, 1e-6);
    ck_assert_float_eq_tol(o.u0_ref, 0.283613312, 1e-6);
    ck_assert_float_eq_tol(o.w0_ref, 0.46412008, 1e-6);
    /* with derivatives du = 1, dw = -2, ku = 2, kw = 0.5, u_ref = -0.35, w_ref = 0,
     * u0 = -0.3, w0 = 0.2:
     * delta1 = 1 + 2 (-0.05) = 0.9; delta2 = -2 + 0.5 (-0.2) = -2.1
     * u0_ref = 0.23882*0.9 - 0.0038418*0.04 + 0.9435*(-0.3) = 0.214938 - 0.000153672 - 0.28305
     *        = -0.068265672
     * w0_ref = 0.23938*(-2.1) - 0.007849*(-0.3)(0.2) + 0.92249*0.2
     *        = -0.502698 + 0.00047094 + 0.184498 = -0.31772906 */
    ck_assert_int_eq(marv_dyn_law(&p, 1.0f, -2.0f, -0.35f, 0.0f, -0.3f, 0.2f, 2.0f, 0.5f, &o),
                     MARV_OK);
    ck_assert_float_eq_tol(o.delta1, 0.9, 1e-6);
    ck_assert_float_eq_tol(o.delta2, -2.1, 1e-6);
    ck_assert_float_eq_tol(o.u0_ref, -0.068265672, 1e-6);
    ck_assert_float_eq_tol(o.w0_ref, -0.31772906, 1e-6);
}
END_TEST

/* The law exactly inverts eq. (12): with the commanded refs, u_dot = delta1, w_dot = delta2. */
START_TEST(test_inverts_model)
{
    marv_dyn_params p = paper();
    int k;
    lcg_seed(31337u);
    for (k = 0; k < 5000; ++k) {
        marv_dyn_output o;
        double udot, wdot;
        const marv_real du = (marv_real)lcg_range(-2, 2), dw = (marv_real)lcg_range(-3, 3);
        const marv_real ur = (marv_real)lcg_range(-1, 1), wr = (marv_real)lcg_range(-2, 2);
        const marv_real u0 = (marv_real)lcg_range(-1, 1), w0 = (marv_real)lcg_range(-2, 2);
        const marv_real ku = (marv_real)lcg_range(0.1, 8), kw = (marv_real)lcg_range(0.1, 8);
        ck_assert_int_eq(marv_dyn_law(&p, du, dw, ur, wr, u0, w0, ku, kw, &o), MARV_OK);
        model(u0, w0, o.u0_ref, o.w0_ref, &udot, &wdot);
        /* delta from its own definition, eqs. (22)-(25), in double */
        ck_assert_double_le(fabs(udot - (du + ku * ((double)ur - u0))), 2e-5 * (1 + fabs(udot)));
        ck_assert_double_le(fabs(wdot - (dw + kw * ((double)wr - w0))), 2e-5 * (1 + fabs(wdot)));
        ck_assert_double_le(fabs(udot - o.delta1), 2e-5 * (1 + fabs(udot)));
        ck_assert_double_le(fabs(wdot - o.delta2), 2e-5 * (1 + fabs(wdot)));
    }
}
END_TEST

/* Closed loop with eq. (12) (RK4, command held over each control period): for a constant
 * reference the errors decay as exp(-ku t), exp(-kw t). dt = 1 ms so that holding the
 * command is negligible. */
static void closed_loop(double ku, double kw, double ur, double wr, double u_init, double w_init,
                        double dt, double t_end, double tol_rel, int check_exp)
{
    marv_dyn d;
    marv_dyn_params p = paper();
    double u = u_init, w = w_init, t = 0.0;
    const int steps = (int)(t_end / dt + 0.5);
    const int sub = 10;
    int k, j;
    p.dt = (marv_real)dt;
    ck_assert_int_eq(marv_dyn_init(&d, &p), MARV_OK);
    for (k = 0; k < steps; ++k) {
        marv_dyn_output o;
        const double h = dt / sub;
        ck_assert_int_eq(marv_dyn_step(&d, (marv_real)ur, (marv_real)wr, (marv_real)u,
                                       (marv_real)w, (marv_real)ku, (marv_real)kw, &o), MARV_OK);
        for (j = 0; j < sub; ++j) {
            double a1, b1, a2, b2, a3, b3, a4, b4;
            model(u, w, o.u0_ref, o.w0_ref, &a1, &b1);
            model(u + 0.5 * h * a1, w + 0.5 * h * b1, o.u0_ref, o.w0_ref, &a2, &b2);
            model(u + 0.5 * h * a2, w + 0.5 * h * b2, o.u0_ref, o.w0_ref, &a3, &b3);
            model(u + h * a3, w + h * b3, o.u0_ref, o.w0_ref, &a4, &b4);
            u += h / 6 * (a1 + 2 * a2 + 2 * a3 + a4);
            w += h / 6 * (b1 + 2 * b2 + 2 * b3 + b4);
        }
        t += dt;
        if (check_exp && t > 0.05) {
            const double eu = (ur - u_init) * exp(-ku * t);
            const double ew = (wr - w_init) * exp(-kw * t);
            ck_assert_double_le(fabs((ur - u) - eu), tol_rel * fabs(ur - u_init) * exp(-ku * t) + 2e-6);
            ck_assert_double_le(fabs((wr - w) - ew), tol_rel * fabs(wr - w_init) * exp(-kw * t) + 2e-6);
        }
    }
    if (!check_exp) {
        ck_assert_double_le(fabs(ur - u), 0.01 * fabs(ur - u_init) + 1e-5);
        ck_assert_double_le(fabs(wr - w), 0.01 * fabs(wr - w_init) + 1e-5);
    }
}

START_TEST(test_closed_loop_exponential)
{
    /* paper gains ku = kw = 4, step from rest to (-0.35 m/s, 0.5 rad/s), 1.5 s */
    closed_loop(4.0, 4.0, -0.35, 0.5, 0.0, 0.0, 0.001, 1.5, 0.02, 1);
    /* different gains, from a moving state */
    closed_loop(2.0, 6.0, 0.3, -0.8, -0.1, 0.4, 0.001, 2.0, 0.02, 1);
    /* the paper's 100 ms period still converges (not exactly exponential: held command) */
    closed_loop(4.0, 4.0, -0.35, 0.5, 0.0, 0.0, 0.1, 3.0, 0.0, 0);
}
END_TEST

START_TEST(test_reference_derivative)
{
    marv_dyn d;
    marv_dyn_params p = paper();
    marv_dyn_output o;
    /* dt = 0.1; ramp u_ref = 0.1 k, w_ref = -0.2 k: first step derivative 0, then
     * 0.1 / 0.1 = 1 and -0.2 / 0.1 = -2 */
    ck_assert_int_eq(marv_dyn_init(&d, &p), MARV_OK);
    ck_assert_int_eq(marv_dyn_step(&d, 0.0f, 0.0f, 0.0f, 0.0f, 4.0f, 4.0f, &o), MARV_OK);
    ck_assert_float_eq(o.du_ref, 0.0f);
    ck_assert_float_eq(o.dw_ref, 0.0f);
    ck_assert_int_eq(marv_dyn_step(&d, 0.1f, -0.2f, 0.0f, 0.0f, 4.0f, 4.0f, &o), MARV_OK);
    ck_assert_float_eq_tol(o.du_ref, 1.0, 1e-5);
    ck_assert_float_eq_tol(o.dw_ref, -2.0, 1e-5);
    /* delta1 = 1 + 4 (0.1 - 0) = 1.4; u0_ref = 0.23882 * 1.4 = 0.334348 */
    ck_assert_float_eq_tol(o.delta1, 1.4, 1e-5);
    ck_assert_float_eq_tol(o.u0_ref, 0.334348, 1e-5);
    /* a rejected step leaves the state alone */
    ck_assert_int_eq(marv_dyn_step(&d, 0.2f, NAN, 0.0f, 0.0f, 4.0f, 4.0f, &o), MARV_E_NONFINITE);
    ck_assert_int_eq(marv_dyn_step(&d, 0.3f, -0.2f, 0.0f, 0.0f, 4.0f, 4.0f, &o), MARV_OK);
    ck_assert_float_eq_tol(o.du_ref, 2.0, 1e-5); /* (0.3 - 0.1) / 0.1 */
    ck_assert_float_eq_tol(o.dw_ref, 0.0, 1e-5);
    /* reset: derivative 0 again */
    marv_dyn_reset(&d);
    ck_assert_int_eq(marv_dyn_step(&d, 5.0f, 5.0f, 0.0f, 0.0f, 4.0f, 4.0f, &o), MARV_OK);
    ck_assert_float_eq(o.du_ref, 0.0f);
    ck_assert_float_eq(o.dw_ref, 0.0f);
}
END_TEST

START_TEST(test_derivative_lowpass)
{
    marv_dyn d;
    marv_dyn_params p = paper();
    marv_dyn_output o;
    /* dt = 0.1, tau = 0.1 => a = 0.1 / 0.2 = 0.5; ramp of slope 1 (raw derivative 1):
     * filtered 0 (first step), 0.5, 0.75, 0.875 */
    p.deriv_tau = 0.1f;
    ck_assert_int_eq(marv_dyn_init(&d, &p), MARV_OK);
    ck_assert_int_eq(marv_dyn_step(&d, 0.0f, 0.0f, 0.0f, 0.0f, 4.0f, 4.0f, &o), MARV_OK);
    ck_assert_float_eq(o.du_ref, 0.0f);
    ck_assert_int_eq(marv_dyn_step(&d, 0.1f, 0.0f, 0.0f, 0.0f, 4.0f, 4.0f, &o), MARV_OK);
    ck_assert_float_eq_tol(o.du_ref, 0.5, 1e-5);
    ck_assert_int_eq(marv_dyn_step(&d, 0.2f, 0.0f, 0.0f, 0.0f, 4.0f, 4.0f, &o), MARV_OK);
    ck_assert_float_eq_tol(o.du_ref, 0.75, 1e-5);
    ck_assert_int_eq(marv_dyn_step(&d, 0.3f, 0.0f, 0.0f, 0.0f, 4.0f, 4.0f, &o), MARV_OK);
    ck_assert_float_eq_tol(o.du_ref, 0.875, 1e-5);
    ck_assert_float_eq_tol(o.dw_ref, 0.0, 1e-7);
    marv_dyn_reset(&d);
    ck_assert_int_eq(marv_dyn_step(&d, 0.4f, 0.0f, 0.0f, 0.0f, 4.0f, 4.0f, &o), MARV_OK);
    ck_assert_float_eq(o.du_ref, 0.0f);
    ck_assert_int_eq(marv_dyn_step(&d, 0.5f, 0.0f, 0.0f, 0.0f, 4.0f, 4.0f, &o), MARV_OK);
    ck_assert_float_eq_tol(o.du_ref, 0.5, 1e-5); /* filter state was reset too */
}
END_TEST

static Suite *dyn_suite(void)
{
    Suite *s = suite_create("marv_dynamic");
    TCase *tp = tcase_create("params");
    TCase *tl = tcase_create("law");
    TCase *ts = tcase_create("state");
    tcase_add_test(tp, test_defaults_and_validation);
    tcase_add_test(tp, test_init_and_step_errors);
    tcase_add_test(tl, test_law_by_hand);
    tcase_add_test(tl, test_inverts_model);
    tcase_add_test(tl, test_closed_loop_exponential);
    tcase_add_test(ts, test_reference_derivative);
    tcase_add_test(ts, test_derivative_lowpass);
    suite_add_tcase(s, tp);
    suite_add_tcase(s, tl);
    suite_add_tcase(s, ts);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(dyn_suite());
    int failed;
    srunner_run_all(sr, CK_NORMAL);
    failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}
