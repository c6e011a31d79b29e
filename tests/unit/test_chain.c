/* Unit tests of marv_chain: geometry (eqs. 1-6), velocity transmission (eqs. 8-11 and the
 * inverse), differential drive, parameter validation. Expected values are hand-computed or
 * come from independent double-precision formulas written here. */
#include <check.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>

#include "marv/marv_chain.h"
#include "../../firmware/src/marv_chain_trusted.h" /* the core's private unchecked variants */
#include "marv/marv_kinematic.h"

#include "test_util.h"

#define PI_D 3.14159265358979323846


static marv_chain_params paper(void)
{
    marv_chain_params p;
    ck_assert_int_eq(marv_chain_default_params(&p), MARV_OK);
    return p;
}

/* ---- parameters ---------------------------------------------------------------------- */

START_TEST(test_defaults)
{
    marv_chain_params p = paper();
    ck_assert_int_eq(p.n_trailers, 2);
    ck_assert_float_eq_tol(p.Lh[0], 0.30, 1e-7);
    ck_assert_float_eq_tol(p.L[1], 0.455, 1e-7);
    ck_assert_float_eq_tol(p.Lh[1], 0.28, 1e-7);
    ck_assert_float_eq_tol(p.L[2], 0.455, 1e-7);
    ck_assert_float_eq_tol(p.b, 0.20, 1e-7);
    ck_assert_float_eq_tol(p.track_m, 0.33, 1e-7);
    ck_assert_float_eq_tol(p.wheel_radius_m, 0.0975, 1e-7);
    ck_assert_int_eq(marv_chain_validate(&p), MARV_OK);
    ck_assert_int_eq(marv_chain_default_params(NULL), MARV_E_NULL);
    ck_assert_int_eq(marv_chain_validate(NULL), MARV_E_NULL);
}
END_TEST

START_TEST(test_validate_each_field)
{
    marv_chain_params p;
    int i;
    const float bad[] = {0.0f, -0.1f, NAN, INFINITY, 0.0005f};

    p = paper(); p.n_trailers = 0;
    ck_assert_int_eq(marv_chain_validate(&p), MARV_CHAIN_E_N);
    p = paper(); p.n_trailers = MARV_MAX_TRAILERS + 1;
    ck_assert_int_eq(marv_chain_validate(&p), MARV_CHAIN_E_N);
    p = paper(); p.n_trailers = -3;
    ck_assert_int_eq(marv_chain_validate(&p), -101);

    for (i = 0; i < 5; ++i) {
        p = paper(); p.L[1] = bad[i];
        ck_assert_int_eq(marv_chain_validate(&p), -111);
        p = paper(); p.L[2] = bad[i];
        ck_assert_int_eq(marv_chain_validate(&p), -112);
        p = paper(); p.b = bad[i];
        ck_assert_int_eq(marv_chain_validate(&p), -140);
        p = paper(); p.track_m = bad[i];
        ck_assert_int_eq(marv_chain_validate(&p), -141);
        p = paper(); p.wheel_radius_m = bad[i];
        ck_assert_int_eq(marv_chain_validate(&p), -142);
    }
    /* Lh negative / non-finite: own code; Lh = 0 (on-axle) or < 1 mm: another code */
    p = paper(); p.Lh[0] = -0.1f;
    ck_assert_int_eq(marv_chain_validate(&p), -120);
    p = paper(); p.Lh[1] = NAN;
    ck_assert_int_eq(marv_chain_validate(&p), -121);
    p = paper(); p.Lh[1] = -INFINITY;
    ck_assert_int_eq(marv_chain_validate(&p), MARV_CHAIN_E_LH(1));
    p = paper(); p.Lh[0] = 0.0f;
    ck_assert_int_eq(marv_chain_validate(&p), -130);
    p = paper(); p.Lh[1] = 0.0f;
    ck_assert_int_eq(marv_chain_validate(&p), -131);
    p = paper(); p.Lh[1] = 0.0005f;
    ck_assert_int_eq(marv_chain_validate(&p), MARV_CHAIN_E_LH_ONAXLE(1));
    /* codes are distinct and inside -100..-199 */
    ck_assert_int_ne(MARV_CHAIN_E_LH(0), MARV_CHAIN_E_LH_ONAXLE(0));
    ck_assert_int_le(MARV_CHAIN_E_LH_ONAXLE(MARV_MAX_TRAILERS - 1), -100);
    ck_assert_int_ge(MARV_CHAIN_E_WHEEL, -199);

    /* unused entries beyond N are not checked; entries of a larger N are */
    p = paper(); p.L[3] = 0.0f; p.Lh[2] = 0.0f;
    ck_assert_int_eq(marv_chain_validate(&p), MARV_OK);
    p.n_trailers = 3;
    ck_assert_int_eq(marv_chain_validate(&p), -113);
    p.L[3] = 0.4f;
    ck_assert_int_eq(marv_chain_validate(&p), -132);
    p.Lh[2] = 0.25f;
    ck_assert_int_eq(marv_chain_validate(&p), MARV_OK);
}
END_TEST

START_TEST(test_functions_reject_bad_params)
{
    marv_chain_params p = paper();
    marv_real g[MARV_MAX_TRAILERS + 1] = {0};
    marv_chain_vel v;
    marv_chain_poses ps;
    marv_pose t = {1.0f, 2.0f, 0.3f};
    marv_real a = 9.0f, b = 9.0f;
    p.Lh[0] = 0.0f;
    ck_assert_int_eq(marv_chain_vel_backward(&p, g, 1.0f, 1.0f, &v), -130);
    ck_assert_float_eq(v.u[0], 0.0f);
    ck_assert_int_eq(marv_chain_vel_forward(&p, g, 1.0f, 1.0f, &v), -130);
    ck_assert_int_eq(marv_chain_poses_from_tractor(&p, &t, g, (marv_real)PI_D, &ps), -130);
    ck_assert_int_eq(marv_chain_tractor_from_control(&p, 0, 0, 0, g, (marv_real)PI_D, &t), -130);
    ck_assert_int_eq(marv_chain_diff_to_wheels(&p, 1.0f, 1.0f, &a, &b), -130);
    ck_assert_float_eq(a, 0.0f);
    ck_assert_int_eq(marv_chain_vel_backward(NULL, g, 1.0f, 1.0f, &v), MARV_E_NULL);
    ck_assert_int_eq(marv_chain_vel_backward(&p, NULL, 1.0f, 1.0f, &v), MARV_E_NULL);
    ck_assert_int_eq(marv_chain_vel_backward(&p, g, 1.0f, 1.0f, NULL), MARV_E_NULL);
}
END_TEST

START_TEST(test_nonfinite_inputs)
{
    marv_chain_params p = paper();
    marv_real g[MARV_MAX_TRAILERS + 1] = {0.0f, 0.1f, 0.2f};
    marv_chain_vel v;
    marv_chain_poses ps;
    marv_pose t = {1.0f, 2.0f, 0.3f};
    marv_real a = 9.0f, b = 9.0f;
    ck_assert_int_eq(marv_chain_vel_backward(&p, g, NAN, 1.0f, &v), MARV_E_NONFINITE);
    ck_assert_float_eq(v.u[0], 0.0f);
    ck_assert_float_eq(v.w[0], 0.0f);
    ck_assert_int_eq(marv_chain_vel_forward(&p, g, 1.0f, INFINITY, &v), MARV_E_NONFINITE);
    ck_assert_float_eq(v.u[2], 0.0f);
    g[2] = NAN;
    ck_assert_int_eq(marv_chain_vel_backward(&p, g, 1.0f, 1.0f, &v), MARV_E_NONFINITE);
    ck_assert_int_eq(marv_chain_poses_from_tractor(&p, &t, g, (marv_real)PI_D, &ps),
                     MARV_E_NONFINITE);
    ck_assert_float_eq(ps.xc, 0.0f);
    g[2] = 0.2f;
    t.psi = NAN;
    ck_assert_int_eq(marv_chain_poses_from_tractor(&p, &t, g, (marv_real)PI_D, &ps),
                     MARV_E_NONFINITE);
    ck_assert_int_eq(marv_chain_tractor_from_control(&p, NAN, 0, 0, g, (marv_real)PI_D, &t),
                     MARV_E_NONFINITE);
    ck_assert_float_eq(t.x, 0.0f);
    ck_assert_int_eq(marv_chain_diff_to_wheels(&p, NAN, 1.0f, &a, &b), MARV_E_NONFINITE);
    ck_assert_float_eq(a, 0.0f);
    ck_assert_float_eq(b, 0.0f);
    a = 3.0f;
    ck_assert_int_eq(marv_chain_diff_from_wheels(&p, 1.0f, INFINITY, &a, &b), MARV_E_NONFINITE);
    ck_assert_float_eq(a, 0.0f);
    /* gamma[0] is ignored, even when NaN */
    g[0] = NAN;
    ck_assert_int_eq(marv_chain_vel_backward(&p, g, 1.0f, 1.0f, &v), MARV_OK);
}
END_TEST

/* ---- geometry ------------------------------------------------------------------------ */

START_TEST(test_poses_straight_by_hand)
{
    /* Straight chain, tractor at (1, 2) heading +x. By hand (paper lengths):
     * hitch1 = 1 - 0.30 = 0.70; x1 = 0.70 - 0.455 = 0.245;
     * hitch2 = 0.245 - 0.28 = -0.035; x2 = -0.035 - 0.455 = -0.49;
     * xc (alpha = pi) = -0.49 - 0.20 = -0.69; all y = 2. */
    marv_chain_params p = paper();
    marv_real g[MARV_MAX_TRAILERS + 1] = {0};
    marv_pose t = {1.0f, 2.0f, 0.0f};
    marv_chain_poses ps;
    ck_assert_int_eq(marv_chain_poses_from_tractor(&p, &t, g, (marv_real)PI_D, &ps), MARV_OK);
    ck_assert_float_eq_tol(ps.hitch_x[1], 0.70, 1e-6);
    ck_assert_float_eq_tol(ps.elem[1].x, 0.245, 1e-6);
    ck_assert_float_eq_tol(ps.hitch_x[2], -0.035, 1e-6);
    ck_assert_float_eq_tol(ps.elem[2].x, -0.49, 1e-6);
    ck_assert_float_eq_tol(ps.xc, -0.69, 1e-6);
    ck_assert_float_eq_tol(ps.yc, 2.0, 1e-6);
    ck_assert_float_eq_tol(ps.elem[2].y, 2.0, 1e-6);
    ck_assert_float_eq_tol(ps.elem[2].psi, 0.0, 1e-7);
    /* alpha = 0: control point ahead of the last axle: -0.49 + 0.20 */
    ck_assert_int_eq(marv_chain_poses_from_tractor(&p, &t, g, 0.0f, &ps), MARV_OK);
    ck_assert_float_eq_tol(ps.xc, -0.29, 1e-6);
}
END_TEST

START_TEST(test_poses_right_angle_by_hand)
{
    /* Tractor at origin heading +x; gamma1 = +90 deg => psi1 = -90 deg (trailer 1 points -y);
     * gamma2 = -90 deg => psi2 = 0. By hand:
     * hitch1 = (-0.30, 0); axle1 = hitch1 - 0.455 (cos -90, sin -90) = (-0.30, 0.455);
     * hitch2 = axle1 - 0.28 (0, -1) = (-0.30, 0.735);
     * axle2 = hitch2 - 0.455 (1, 0) = (-0.755, 0.735); xc = axle2 - 0.20 (1, 0) = (-0.955, 0.735). */
    marv_chain_params p = paper();
    marv_real g[MARV_MAX_TRAILERS + 1] = {0.0f, (marv_real)(PI_D / 2), (marv_real)(-PI_D / 2)};
    marv_pose t = {0.0f, 0.0f, 0.0f};
    marv_chain_poses ps;
    ck_assert_int_eq(marv_chain_poses_from_tractor(&p, &t, g, (marv_real)PI_D, &ps), MARV_OK);
    ck_assert_float_eq_tol(ps.elem[1].psi, -PI_D / 2, 1e-6);
    ck_assert_float_eq_tol(ps.elem[1].x, -0.30, 1e-6);
    ck_assert_float_eq_tol(ps.elem[1].y, 0.455, 1e-6);
    ck_assert_float_eq_tol(ps.hitch_x[2], -0.30, 1e-6);
    ck_assert_float_eq_tol(ps.hitch_y[2], 0.735, 1e-6);
    ck_assert_float_eq_tol(ps.elem[2].psi, 0.0, 1e-6);
    ck_assert_float_eq_tol(ps.elem[2].x, -0.755, 1e-6);
    ck_assert_float_eq_tol(ps.elem[2].y, 0.735, 1e-6);
    ck_assert_float_eq_tol(ps.xc, -0.955, 1e-6);
    ck_assert_float_eq_tol(ps.yc, 0.735, 1e-6);
}
END_TEST

START_TEST(test_poses_paper_eqs_random)
{
    /* Against the paper's own closed forms (1)-(4) for N = 2 and alpha = pi, in double. */
    marv_chain_params p = paper();
    int k;
    lcg_seed(12345u);
    for (k = 0; k < 2000; ++k) {
        const double x0 = lcg_range(-5, 5), y0 = lcg_range(-5, 5), psi0 = lcg_range(-3, 3);
        const double g1 = lcg_range(-1.5, 1.5), g2 = lcg_range(-1.5, 1.5);
        const double psi1 = psi0 - g1, psi2 = psi1 - g2;                 /* eqs. (5)-(6) */
        const double x1 = x0 - 0.30 * cos(psi0) - 0.455 * cos(psi1);      /* eq. (1) */
        const double y1 = y0 - 0.30 * sin(psi0) - 0.455 * sin(psi1);      /* eq. (2) */
        const double xc = x1 - 0.28 * cos(psi1) - (0.455 + 0.20) * cos(psi2); /* eq. (3) */
        const double yc = y1 - 0.28 * sin(psi1) - (0.455 + 0.20) * sin(psi2); /* eq. (4) */
        marv_real g[MARV_MAX_TRAILERS + 1] = {0.0f, (marv_real)g1, (marv_real)g2};
        marv_pose t = {(marv_real)x0, (marv_real)y0, (marv_real)psi0};
        marv_chain_poses ps;
        ck_assert_int_eq(marv_chain_poses_from_tractor(&p, &t, g, (marv_real)PI_D, &ps), MARV_OK);
        ck_assert_float_eq_tol(ps.elem[1].x, x1, 2e-5);
        ck_assert_float_eq_tol(ps.elem[1].y, y1, 2e-5);
        ck_assert_float_eq_tol(ps.xc, xc, 2e-5);
        ck_assert_float_eq_tol(ps.yc, yc, 2e-5);
        ck_assert_float_eq_tol(cos(ps.elem[2].psi), cos(psi2), 1e-5);
        ck_assert_float_eq_tol(sin(ps.elem[2].psi), sin(psi2), 1e-5);
    }
}
END_TEST

START_TEST(test_inverse_pose_roundtrip)
{
    int k;
    lcg_seed(777u);
    for (k = 0; k < 3000; ++k) {
        marv_chain_params p = paper();
        marv_real g[MARV_MAX_TRAILERS + 1] = {0};
        marv_pose t, back;
        marv_chain_poses ps;
        marv_real alpha = (k % 2) ? (marv_real)PI_D : (marv_real)lcg_range(-3.1, 3.1);
        int i;
        p.n_trailers = 1 + (int)(lcg_uniform() * MARV_MAX_TRAILERS);
        for (i = 1; i <= p.n_trailers; ++i) {
            p.L[i] = (marv_real)lcg_range(0.1, 1.0);
            p.Lh[i - 1] = (marv_real)lcg_range(0.05, 0.6);
            g[i] = (marv_real)lcg_range(-1.5, 1.5);
        }
        t.x = (marv_real)lcg_range(-10, 10);
        t.y = (marv_real)lcg_range(-10, 10);
        t.psi = (marv_real)lcg_range(-3.1, 3.1);
        ck_assert_int_eq(marv_chain_poses_from_tractor(&p, &t, g, alpha, &ps), MARV_OK);
        ck_assert_int_eq(marv_chain_tractor_from_control(&p, ps.xc, ps.yc,
                                                         ps.elem[p.n_trailers].psi, g, alpha,
                                                         &back), MARV_OK);
        ck_assert_float_eq_tol(back.x, t.x, 5e-5);
        ck_assert_float_eq_tol(back.y, t.y, 5e-5);
        ck_assert_float_eq_tol(cos(back.psi), cos(t.psi), 2e-5);
        ck_assert_float_eq_tol(sin(back.psi), sin(t.psi), 2e-5);
        ck_assert_float_le(fabsf(back.psi), (float)PI_D + 1e-6f);
    }
}
END_TEST

/* ---- velocity transmission ----------------------------------------------------------- */

START_TEST(test_backward_by_hand)
{
    marv_chain_params p = paper();
    marv_real g[MARV_MAX_TRAILERS + 1] = {0};
    marv_chain_vel v;
    /* gamma = 0: u passes unchanged; w_{i-1} = -w_i L_i / Lh_{i-1}:
     * uN = -0.35, wN = 0.1: w1 = -0.1 * 0.455 / 0.28 = -0.1625;
     * w0 = 0.1625 * 0.455 / 0.30 = 0.246458333... */
    ck_assert_int_eq(marv_chain_vel_backward(&p, g, -0.35f, 0.1f, &v), MARV_OK);
    ck_assert_float_eq_tol(v.u[2], -0.35, 1e-7);
    ck_assert_float_eq_tol(v.w[2], 0.1, 1e-7);
    ck_assert_float_eq_tol(v.u[1], -0.35, 1e-6);
    ck_assert_float_eq_tol(v.w[1], -0.1625, 1e-6);
    ck_assert_float_eq_tol(v.u[0], -0.35, 1e-6);
    ck_assert_float_eq_tol(v.w[0], 0.2464583333, 1e-6);

    /* gamma1 = gamma2 = 90 deg: u_{i-1} = w_i L_i, w_{i-1} = u_i / Lh_{i-1}:
     * u2 = 0.2, w2 = 0.5: u1 = 0.2275, w1 = 0.2 / 0.28 = 0.714285714;
     * u0 = 0.714285714 * 0.455 = 0.325, w0 = 0.2275 / 0.30 = 0.758333333 */
    g[1] = (marv_real)(PI_D / 2);
    g[2] = (marv_real)(PI_D / 2);
    ck_assert_int_eq(marv_chain_vel_backward(&p, g, 0.2f, 0.5f, &v), MARV_OK);
    ck_assert_float_eq_tol(v.u[1], 0.2275, 1e-6);
    ck_assert_float_eq_tol(v.w[1], 0.7142857143, 1e-6);
    ck_assert_float_eq_tol(v.u[0], 0.325, 1e-6);
    ck_assert_float_eq_tol(v.w[0], 0.7583333333, 1e-6);

    /* gamma1 = 30 deg, gamma2 = -20 deg, paper formulas (8)-(11) in double */
    {
        const double g1 = 30.0 * PI_D / 180.0, g2 = -20.0 * PI_D / 180.0;
        const double u2 = -0.35, w2 = 0.3;
        const double u1 = u2 * cos(g2) + w2 * 0.455 * sin(g2);              /* eq. (8) */
        const double w1 = u2 * sin(g2) / 0.28 - w2 * 0.455 * cos(g2) / 0.28; /* eq. (9) */
        const double u0 = u1 * cos(g1) + w1 * 0.455 * sin(g1);              /* eq. (10) */
        const double w0 = u1 * sin(g1) / 0.30 - w1 * 0.455 * cos(g1) / 0.30; /* eq. (11) */
        g[1] = (marv_real)g1;
        g[2] = (marv_real)g2;
        ck_assert_int_eq(marv_chain_vel_backward(&p, g, (marv_real)u2, (marv_real)w2, &v),
                         MARV_OK);
        ck_assert_float_eq_tol(v.u[1], u1, 1e-6);
        ck_assert_float_eq_tol(v.w[1], w1, 1e-6);
        ck_assert_float_eq_tol(v.u[0], u0, 1e-6);
        ck_assert_float_eq_tol(v.w[0], w0, 1e-6);
    }
}
END_TEST

START_TEST(test_forward_by_hand)
{
    marv_chain_params p = paper();
    marv_real g[MARV_MAX_TRAILERS + 1] = {0};
    marv_chain_vel v;
    /* gamma = 0: u unchanged, w_i = -w_{i-1} Lh_{i-1} / L_i:
     * w0 = 0.2: w1 = -0.2 * 0.30 / 0.455 = -0.131868132; w2 = 0.131868132 * 0.28 / 0.455
     *      = 0.081149619 */
    ck_assert_int_eq(marv_chain_vel_forward(&p, g, 0.3f, 0.2f, &v), MARV_OK);
    ck_assert_float_eq_tol(v.u[0], 0.3, 1e-7);
    ck_assert_float_eq_tol(v.u[2], 0.3, 1e-6);
    ck_assert_float_eq_tol(v.w[1], -0.1318681319, 1e-6);
    ck_assert_float_eq_tol(v.w[2], 0.0811496196, 1e-6);
    /* gamma = 90 deg: u_i = w_{i-1} Lh_{i-1}, w_i = u_{i-1} / L_i:
     * u0 = 0.455, w0 = 1: u1 = 0.30, w1 = 1; u2 = 0.28, w2 = 0.30/0.455 = 0.659340659 */
    g[1] = (marv_real)(PI_D / 2);
    g[2] = (marv_real)(PI_D / 2);
    ck_assert_int_eq(marv_chain_vel_forward(&p, g, 0.455f, 1.0f, &v), MARV_OK);
    ck_assert_float_eq_tol(v.u[1], 0.30, 1e-6);
    ck_assert_float_eq_tol(v.w[1], 1.0, 1e-6);
    ck_assert_float_eq_tol(v.u[2], 0.28, 1e-6);
    ck_assert_float_eq_tol(v.w[2], 0.6593406593, 1e-6);
}
END_TEST

static double rel_err(double a, double b, double scale)
{
    return fabs(a - b) / (scale > 1e-3 ? scale : 1e-3);
}

START_TEST(test_forward_backward_identity_random)
{
    int k;
    double worst = 0.0;
    lcg_seed(2021u);
    for (k = 0; k < 5000; ++k) {
        marv_chain_params p = paper();
        marv_real g[MARV_MAX_TRAILERS + 1] = {0};
        marv_chain_vel f, b2;
        double u0, w0, scale;
        int i;
        p.n_trailers = 1 + (int)(lcg_uniform() * MARV_MAX_TRAILERS);
        for (i = 1; i <= p.n_trailers; ++i) {
            p.L[i] = (marv_real)lcg_range(0.1, 1.0);
            p.Lh[i - 1] = (marv_real)lcg_range(0.05, 0.6);
            g[i] = (marv_real)lcg_range(-1.55, 1.55);
        }
        u0 = lcg_range(-1.0, 1.0);
        w0 = lcg_range(-2.0, 2.0);
        /* forward then backward returns every element's velocity */
        ck_assert_int_eq(marv_chain_vel_forward(&p, g, (marv_real)u0, (marv_real)w0, &f), MARV_OK);
        ck_assert_int_eq(marv_chain_vel_backward(&p, g, f.u[p.n_trailers], f.w[p.n_trailers],
                                                 &b2), MARV_OK);
        for (i = 0; i <= p.n_trailers; ++i) {
            scale = fabs(f.u[i]) + fabs(f.w[i]);
            worst = fmax(worst, rel_err(b2.u[i], f.u[i], scale));
            worst = fmax(worst, rel_err(b2.w[i], f.w[i], scale));
        }
        scale = fabs(u0) + fabs(w0);
        ck_assert_double_le(rel_err(b2.u[0], u0, scale), 1e-4);
        ck_assert_double_le(rel_err(b2.w[0], w0, scale), 1e-4);
        /* backward then forward */
        ck_assert_int_eq(marv_chain_vel_backward(&p, g, (marv_real)u0, (marv_real)w0, &b2),
                         MARV_OK);
        ck_assert_int_eq(marv_chain_vel_forward(&p, g, b2.u[0], b2.w[0], &f), MARV_OK);
        ck_assert_double_le(rel_err(f.u[p.n_trailers], u0, scale), 1e-4);
        ck_assert_double_le(rel_err(f.w[p.n_trailers], w0, scale), 1e-4);
    }
    ck_assert_double_le(worst, 1e-4);
}
END_TEST

/* Physical check, independent of eqs. (8)-(11): move the tractor by (u0, w0) and the joints
 * by gamma_i_dot = w_{i-1} - w_i for +-h; each trailer axle must move along its heading with
 * speed u_i (no side slip) and turn with w_i. Central differences of the poses. */
START_TEST(test_velocity_consistent_with_geometry)
{
    int k;
    lcg_seed(99u);
    for (k = 0; k < 300; ++k) {
        marv_chain_params p = paper();
        marv_real g[MARV_MAX_TRAILERS + 1] = {0}, gp[MARV_MAX_TRAILERS + 1] = {0},
                  gm[MARV_MAX_TRAILERS + 1] = {0};
        marv_chain_vel v;
        marv_chain_poses a, b;
        marv_pose t, tp, tm;
        const double h = 1e-3;
        int i;
        p.n_trailers = 1 + (int)(lcg_uniform() * MARV_MAX_TRAILERS);
        for (i = 1; i <= p.n_trailers; ++i) {
            p.L[i] = (marv_real)lcg_range(0.2, 0.8);
            p.Lh[i - 1] = (marv_real)lcg_range(0.1, 0.5);
            g[i] = (marv_real)lcg_range(-1.2, 1.2);
        }
        t.x = (marv_real)lcg_range(-1, 1);
        t.y = (marv_real)lcg_range(-1, 1);
        t.psi = (marv_real)lcg_range(-3, 3);
        ck_assert_int_eq(marv_chain_vel_forward(&p, g, (marv_real)lcg_range(-0.5, 0.5),
                                                (marv_real)lcg_range(-1, 1), &v), MARV_OK);
        tp = t;
        tm = t;
        tp.x = (marv_real)(t.x + h * v.u[0] * cos(t.psi));
        tp.y = (marv_real)(t.y + h * v.u[0] * sin(t.psi));
        tp.psi = (marv_real)(t.psi + h * v.w[0]);
        tm.x = (marv_real)(t.x - h * v.u[0] * cos(t.psi));
        tm.y = (marv_real)(t.y - h * v.u[0] * sin(t.psi));
        tm.psi = (marv_real)(t.psi - h * v.w[0]);
        for (i = 1; i <= p.n_trailers; ++i) {
            gp[i] = (marv_real)(g[i] + h * (v.w[i - 1] - v.w[i]));
            gm[i] = (marv_real)(g[i] - h * (v.w[i - 1] - v.w[i]));
        }
        ck_assert_int_eq(marv_chain_poses_from_tractor(&p, &tp, gp, (marv_real)PI_D, &a), MARV_OK);
        ck_assert_int_eq(marv_chain_poses_from_tractor(&p, &tm, gm, (marv_real)PI_D, &b), MARV_OK);
        for (i = 1; i <= p.n_trailers; ++i) {
            double psi_i = t.psi; /* psi_i = psi_0 - gamma_1 - ... - gamma_i */
            int j;
            double dx, dy, along, side;
            for (j = 1; j <= i; ++j) {
                psi_i -= g[j];
            }
            dx = ((double)a.elem[i].x - (double)b.elem[i].x) / (2 * h);
            dy = ((double)a.elem[i].y - (double)b.elem[i].y) / (2 * h);
            along = dx * cos(psi_i) + dy * sin(psi_i);
            side = -dx * sin(psi_i) + dy * cos(psi_i);
            ck_assert_double_le(fabs(along - v.u[i]), 2e-3);
            ck_assert_double_le(fabs(side), 2e-3);
        }
    }
}
END_TEST

/* ---- differential drive -------------------------------------------------------------- */

START_TEST(test_diff_drive)
{
    marv_chain_params p = paper();
    marv_real vl, vr, u, w;
    /* u = 0.3, w = 1: v = 0.3 -+ 0.165 */
    ck_assert_int_eq(marv_chain_diff_to_wheels(&p, 0.3f, 1.0f, &vl, &vr), MARV_OK);
    ck_assert_float_eq_tol(vl, 0.135, 1e-6);
    ck_assert_float_eq_tol(vr, 0.465, 1e-6);
    /* vl = -0.1, vr = 0.23: u = 0.065, w = 0.33/0.33 = 1 */
    ck_assert_int_eq(marv_chain_diff_from_wheels(&p, -0.1f, 0.23f, &u, &w), MARV_OK);
    ck_assert_float_eq_tol(u, 0.065, 1e-6);
    ck_assert_float_eq_tol(w, 1.0, 1e-6);
    /* round trip */
    ck_assert_int_eq(marv_chain_diff_to_wheels(&p, -0.35f, -0.7f, &vl, &vr), MARV_OK);
    ck_assert_int_eq(marv_chain_diff_from_wheels(&p, vl, vr, &u, &w), MARV_OK);
    ck_assert_float_eq_tol(u, -0.35, 1e-6);
    ck_assert_float_eq_tol(w, -0.7, 1e-6);
    ck_assert_int_eq(marv_chain_diff_to_wheels(&p, 0.0f, 0.0f, NULL, &vr), MARV_E_NULL);
    ck_assert_int_eq(marv_chain_diff_from_wheels(NULL, 0.0f, 0.0f, &u, &w), MARV_E_NULL);
}
END_TEST

/* The _trusted variants (no parameter check, for the controller's validated configuration)
 * give exactly the public functions' results and return codes on valid parameters, and still
 * check every other argument. */
START_TEST(test_trusted_variants_equal_the_checked_ones)
{
    marv_chain_params p;
    const marv_pose tr = {1.0f, -2.0f, 0.3f};
    int k;
    ck_assert_int_eq(marv_chain_default_params(&p), MARV_OK);
    srand(7);
    for (k = 0; k < 2000; ++k) {
        marv_real g[MARV_MAX_TRAILERS + 1] = {0};
        marv_chain_vel a;
        marv_chain_vel b;
        marv_chain_poses pa;
        marv_chain_poses pb;
        marv_real l1, r1, l2, r2, u1, w1, u2, w2;
        const marv_real u = (marv_real)(rand() % 2001 - 1000) * 1e-3f;
        const marv_real w = (marv_real)(rand() % 2001 - 1000) * 1e-3f;
        int i;
        for (i = 1; i <= p.n_trailers; ++i) {
            g[i] = (marv_real)(rand() % 3001 - 1500) * 1e-3f;
        }
        ck_assert_int_eq(marv_chain_vel_backward(&p, g, u, w, &a),
                         marv_chain_vel_backward_trusted(&p, g, u, w, &b));
        ck_assert_mem_eq(&a, &b, sizeof(a));
        ck_assert_int_eq(marv_chain_vel_forward(&p, g, u, w, &a),
                         marv_chain_vel_forward_trusted(&p, g, u, w, &b));
        ck_assert_mem_eq(&a, &b, sizeof(a));
        ck_assert_int_eq(marv_chain_poses_from_tractor(&p, &tr, g, w, &pa),
                         marv_chain_poses_from_tractor_trusted(&p, &tr, g, w, &pb));
        ck_assert_mem_eq(&pa, &pb, sizeof(pa));
        ck_assert_int_eq(marv_chain_diff_to_wheels(&p, u, w, &l1, &r1),
                         marv_chain_diff_to_wheels_trusted(&p, u, w, &l2, &r2));
        ck_assert(l1 == l2 && r1 == r2);
        ck_assert_int_eq(marv_kin_to_tractor(&p, g, u, w, &u1, &w1, &a),
                         marv_kin_to_tractor_trusted(&p, g, u, w, &u2, &w2, &b));
        ck_assert(u1 == u2 && w1 == w2);
        ck_assert_mem_eq(&a, &b, sizeof(a));
    }
    { /* the other arguments are still checked */
        marv_real g[MARV_MAX_TRAILERS + 1] = {0};
        marv_chain_vel v;
        g[1] = NAN;
        ck_assert_int_eq(marv_chain_vel_backward_trusted(&p, g, 0.1f, 0.0f, &v), MARV_E_NONFINITE);
        ck_assert_int_eq(marv_chain_vel_forward_trusted(&p, NULL, 0.1f, 0.0f, &v), MARV_E_NULL);
    }
}
END_TEST

static Suite *chain_suite(void)
{
    Suite *s = suite_create("marv_chain");
    TCase *tp = tcase_create("params");
    TCase *tg = tcase_create("geometry");
    TCase *tv = tcase_create("velocity");
    tcase_add_test(tp, test_defaults);
    tcase_add_test(tp, test_validate_each_field);
    tcase_add_test(tp, test_functions_reject_bad_params);
    tcase_add_test(tp, test_nonfinite_inputs);
    tcase_add_test(tg, test_poses_straight_by_hand);
    tcase_add_test(tg, test_poses_right_angle_by_hand);
    tcase_add_test(tg, test_poses_paper_eqs_random);
    tcase_add_test(tg, test_inverse_pose_roundtrip);
    tcase_add_test(tv, test_backward_by_hand);
    tcase_add_test(tv, test_forward_by_hand);
    tcase_add_test(tv, test_forward_backward_identity_random);
    tcase_add_test(tv, test_velocity_consistent_with_geometry);
    tcase_add_test(tv, test_diff_drive);
    tcase_add_test(tv, test_trusted_variants_equal_the_checked_ones);
    suite_add_tcase(s, tp);
    suite_add_tcase(s, tg);
    suite_add_tcase(s, tv);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(chain_suite());
    int failed;
    srunner_run_all(sr, CK_NORMAL);
    failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}
