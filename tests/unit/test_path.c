/* Unit tests of marv_path: evaluation, closest point and tracking.
 * Expectations are independent of the module: hand-computed values, the curves re-implemented
 * here in double precision, numerical derivatives, brute-force dense sampling and a polygonal
 * (chord-sum) quadrature of the arc length. */
#include <check.h>
#include <math.h>
#include <stdlib.h>

#include "marv/marv_path.h"

#define A_LEM 2.0

/* ---- reference curves in double ------------------------------------------------------- */

static void ref_lem(double a, double t, double *x, double *y)
{
    const double d = 1.0 + sin(t) * sin(t);
    *x = a * cos(t) / d;
    *y = a * sin(t) * cos(t) / d;
}

static void ref_lem_d1(double a, double t, double *dx, double *dy)
{
    const double h = 1e-5;
    double x1, y1, x2, y2;
    ref_lem(a, t - h, &x1, &y1);
    ref_lem(a, t + h, &x2, &y2);
    *dx = (x2 - x1) / (2.0 * h);
    *dy = (y2 - y1) / (2.0 * h);
}

/* Signed curvature of the lemniscate from second finite differences. */
static double ref_lem_kappa(double a, double t)
{
    const double h = 1e-4;
    double x0, y0, x1, y1, x2, y2, dx, dy, ddx, ddy;
    ref_lem(a, t - h, &x1, &y1);
    ref_lem(a, t, &x0, &y0);
    ref_lem(a, t + h, &x2, &y2);
    dx = (x2 - x1) / (2.0 * h);
    dy = (y2 - y1) / (2.0 * h);
    ddx = (x2 - 2.0 * x0 + x1) / (h * h);
    ddy = (y2 - 2.0 * y0 + y1) / (h * h);
    return (dx * ddy - dy * ddx) / pow(dx * dx + dy * dy, 1.5);
}

/* Lap length by the chord sum of a dense polygon (independent of ds/dt). */
static double ref_lem_length(double a)
{
    const int n = 2000000;
    double len = 0.0, xp, yp, x, y;
    int k;
    ref_lem(a, 0.0, &xp, &yp);
    for (k = 1; k <= n; ++k) {
        ref_lem(a, 2.0 * M_PI * k / n, &x, &y);
        len += hypot(x - xp, y - yp);
        xp = x;
        yp = y;
    }
    return len;
}

static double wrap(double a)
{
    while (a > M_PI) {
        a -= 2.0 * M_PI;
    }
    while (a <= -M_PI) {
        a += 2.0 * M_PI;
    }
    return a;
}

/* Brute-force distance from (qx, qy) to the lemniscate by dense sampling. */
static double brute_lem(double a, double qx, double qy)
{
    const int n = 400000;
    double best = 1e30, x, y;
    int k;
    for (k = 0; k < n; ++k) {
        ref_lem(a, -M_PI + 2.0 * M_PI * k / n, &x, &y);
        const double d = hypot(qx - x, qy - y);
        if (d < best) {
            best = d;
        }
    }
    return best;
}

static double brute_poly(const double *px, const double *py, int n, double qx, double qy)
{
    double best = 1e30;
    int k, j;
    for (k = 0; k + 1 < n; ++k) {
        for (j = 0; j <= 20000; ++j) {
            const double u = j / 20000.0;
            const double x = px[k] + u * (px[k + 1] - px[k]);
            const double y = py[k] + u * (py[k + 1] - py[k]);
            const double d = hypot(qx - x, qy - y);
            if (d < best) {
                best = d;
            }
        }
    }
    return best;
}

/* Deterministic pseudo-random numbers in [lo, hi]. */
static unsigned long rng_state = 12345u;
static double urand(double lo, double hi)
{
    rng_state = (rng_state * 1103515245u + 12345u) & 0x7fffffffu;
    return lo + (hi - lo) * (double)rng_state / 2147483647.0;
}

/* ---- evaluation -------------------------------------------------------------------------- */

START_TEST(test_lem_points_hand)
{
    marv_path p;
    marv_path_point e;
    ck_assert_int_eq(marv_path_init_lemniscate(&p, MARV_R(2.0)), MARV_OK);
    /* t = 0: (a, 0), tangent +y, ds/dt = a, kappa = 3/a. */
    ck_assert_int_eq(marv_path_eval(&p, MARV_R(0.0), &e), MARV_OK);
    ck_assert_double_eq_tol(e.x, 2.0, 1e-6);
    ck_assert_double_eq_tol(e.y, 0.0, 1e-6);
    ck_assert_double_eq_tol(e.tx, 0.0, 1e-6);
    ck_assert_double_eq_tol(e.ty, 1.0, 1e-6);
    ck_assert_double_eq_tol(e.heading, M_PI / 2.0, 1e-6);
    ck_assert_double_eq_tol(e.ds_dt, 2.0, 1e-6);
    ck_assert_double_eq_tol(e.kappa, 1.5, 1e-5);
    /* t = pi/2: the crossing (0, 0), heading -135 deg, ds/dt = a/sqrt(2), no curvature. */
    ck_assert_int_eq(marv_path_eval(&p, MARV_R(1.5707963267948966), &e), MARV_OK);
    ck_assert_double_eq_tol(e.x, 0.0, 1e-6);
    ck_assert_double_eq_tol(e.y, 0.0, 1e-6);
    ck_assert_double_eq_tol(e.tx, -sqrt(0.5), 1e-6);
    ck_assert_double_eq_tol(e.ty, -sqrt(0.5), 1e-6);
    ck_assert_double_eq_tol(e.ds_dt, 2.0 / sqrt(2.0), 1e-6);
    ck_assert_double_eq_tol(e.kappa, 0.0, 1e-5);
    /* t = pi/4: sin = cos = 1/sqrt2, 1 + sin^2 = 3/2: x = 2 (1/sqrt2)/(3/2) = 2 sqrt2/3,
     * y = 2 (1/2)/(3/2) = 2/3. Tangent: (-(1/sqrt2)(5/2), -1/2)/(3/2)^1.5. */
    ck_assert_int_eq(marv_path_eval(&p, MARV_R(0.78539816339744831), &e), MARV_OK);
    ck_assert_double_eq_tol(e.x, 2.0 * sqrt(2.0) / 3.0, 1e-6);
    ck_assert_double_eq_tol(e.y, 2.0 / 3.0, 1e-6);
    ck_assert_double_eq_tol(e.tx, -(2.5 / sqrt(2.0)) / pow(1.5, 1.5), 1e-6);
    ck_assert_double_eq_tol(e.ty, -0.5 / pow(1.5, 1.5), 1e-6);
    /* t = pi: (-a, 0), tangent +y, left lobe clockwise: kappa = -3/a. */
    ck_assert_int_eq(marv_path_eval(&p, MARV_R(3.14159265358979), &e), MARV_OK);
    ck_assert_double_eq_tol(e.x, -2.0, 1e-6);
    ck_assert_double_eq_tol(e.y, 0.0, 1e-6);
    ck_assert_double_eq_tol(e.kappa, -1.5, 1e-5);
    /* Periodicity: t + 2pi gives the same point. */
    ck_assert_int_eq(marv_path_eval(&p, MARV_R(0.78539816339744831) + MARV_TWO_PI, &e), MARV_OK);
    ck_assert_double_eq_tol(e.x, 2.0 * sqrt(2.0) / 3.0, 1e-5);
    ck_assert_double_eq_tol(e.y, 2.0 / 3.0, 1e-5);
}
END_TEST

START_TEST(test_lem_tangent_numeric)
{
    marv_path p;
    marv_path_point e;
    int k;
    ck_assert_int_eq(marv_path_init_lemniscate(&p, MARV_R(2.0)), MARV_OK);
    for (k = 0; k < 100; ++k) {
        const double t = -M_PI + 2.0 * M_PI * (k + 0.37) / 100.0;
        double dx, dy, n;
        ck_assert_int_eq(marv_path_eval(&p, (marv_real)t, &e), MARV_OK);
        ck_assert_double_eq_tol(hypot(e.tx, e.ty), 1.0, 1e-6);
        ref_lem_d1(A_LEM, t, &dx, &dy);
        n = hypot(dx, dy);
        ck_assert_double_eq_tol(e.tx, dx / n, 1e-5);
        ck_assert_double_eq_tol(e.ty, dy / n, 1e-5);
        ck_assert_double_eq_tol(wrap(e.heading - atan2(dy, dx)), 0.0, 1e-5);
    }
}
END_TEST

/* ds/dt = a / sqrt(1 + sin^2 t): checked against |dP/dt| from the numerical derivative. */
START_TEST(test_lem_speed_identity)
{
    marv_path p;
    marv_path_point e;
    int k;
    const double a = 3.5;
    ck_assert_int_eq(marv_path_init_lemniscate(&p, (marv_real)a), MARV_OK);
    for (k = 0; k < 64; ++k) {
        const double t = -M_PI + 2.0 * M_PI * (k + 0.5) / 64.0;
        double dx, dy;
        ref_lem_d1(a, t, &dx, &dy);
        ck_assert_double_eq_tol(hypot(dx, dy), a / sqrt(1.0 + sin(t) * sin(t)), 1e-7);
        ck_assert_int_eq(marv_path_eval(&p, (marv_real)t, &e), MARV_OK);
        ck_assert_double_eq_tol(e.ds_dt, hypot(dx, dy), 1e-5);
    }
}
END_TEST

START_TEST(test_lem_curvature)
{
    marv_path p;
    marv_path_point e;
    int k;
    ck_assert_int_eq(marv_path_init_lemniscate(&p, MARV_R(2.0)), MARV_OK);
    ck_assert_int_eq(marv_path_eval(&p, MARV_R(0.0), &e), MARV_OK);
    ck_assert_double_eq_tol(e.kappa, 3.0 / A_LEM, 1e-5);
    for (k = 0; k < 50; ++k) {
        const double t = -M_PI + 2.0 * M_PI * (k + 0.21) / 50.0;
        const double kref = ref_lem_kappa(A_LEM, t);
        double x, y;
        ck_assert_int_eq(marv_path_eval(&p, (marv_real)t, &e), MARV_OK);
        ref_lem(A_LEM, t, &x, &y);
        /* |kappa| = 3 rho / a^2 */
        ck_assert_double_eq_tol(fabs(e.kappa), 3.0 * hypot(x, y) / (A_LEM * A_LEM), 1e-5);
        ck_assert_double_eq_tol(e.kappa, kref, 1e-4);
    }
}
END_TEST

START_TEST(test_circle_eval)
{
    marv_path p;
    marv_path_point e;
    ck_assert_int_eq(marv_path_init_circle(&p, MARV_R(1.5)), MARV_OK);
    ck_assert_int_eq(marv_path_eval(&p, MARV_R(0.5), &e), MARV_OK);
    ck_assert_double_eq_tol(e.x, 1.5 * cos(0.5), 1e-6);
    ck_assert_double_eq_tol(e.y, 1.5 * sin(0.5), 1e-6);
    ck_assert_double_eq_tol(e.tx, -sin(0.5), 1e-6);
    ck_assert_double_eq_tol(e.ty, cos(0.5), 1e-6);
    ck_assert_double_eq_tol(e.kappa, 1.0 / 1.5, 1e-6);
    ck_assert_double_eq_tol(e.ds_dt, 1.5, 1e-6);
    ck_assert_double_eq_tol(marv_path_length(&p), 2.0 * M_PI * 1.5, 1e-5);
    ck_assert_int_eq(marv_path_is_closed(&p), 1);
}
END_TEST

START_TEST(test_line_eval)
{
    marv_path p;
    marv_path_point e;
    ck_assert_int_eq(marv_path_init_line(&p, MARV_R(1.0), MARV_R(2.0), MARV_R(3.0), MARV_R(4.0)),
                     MARV_OK);
    ck_assert_int_eq(marv_path_eval(&p, MARV_R(5.0), &e), MARV_OK);
    ck_assert_double_eq_tol(e.x, 1.0 + 3.0, 1e-6);
    ck_assert_double_eq_tol(e.y, 2.0 + 4.0, 1e-6);
    ck_assert_double_eq_tol(e.tx, 0.6, 1e-6);
    ck_assert_double_eq_tol(e.ty, 0.8, 1e-6);
    ck_assert_double_eq_tol(e.kappa, 0.0, 1e-9);
    ck_assert_int_eq(marv_path_eval(&p, MARV_R(-5.0), &e), MARV_OK); /* extends backwards */
    ck_assert_double_eq_tol(e.x, 1.0 - 3.0, 1e-6);
    ck_assert_double_eq_tol(e.y, 2.0 - 4.0, 1e-6);
    ck_assert_int_eq(marv_path_is_closed(&p), 0);
    ck_assert_int_eq(marv_path_init_line_heading(&p, MARV_R(0.0), MARV_R(0.0), MARV_R(1.5707963)),
                     MARV_OK);
    ck_assert_int_eq(marv_path_eval(&p, MARV_R(2.0), &e), MARV_OK);
    ck_assert_double_eq_tol(e.x, 0.0, 1e-6);
    ck_assert_double_eq_tol(e.y, 2.0, 1e-6);
    ck_assert_double_eq_tol(e.heading, M_PI / 2.0, 1e-6);
}
END_TEST

/* L-shaped polyline (0,0) -> (2,0) -> (2,2) -> (0,2) (corners of 90 deg). */
static const marv_real PX[4] = {MARV_R(0.0), MARV_R(2.0), MARV_R(2.0), MARV_R(0.0)};
static const marv_real PY[4] = {MARV_R(0.0), MARV_R(0.0), MARV_R(2.0), MARV_R(2.0)};
static const double PXD[4] = {0.0, 2.0, 2.0, 0.0};
static const double PYD[4] = {0.0, 0.0, 2.0, 2.0};

START_TEST(test_polyline_eval)
{
    marv_path p;
    marv_path_point e;
    ck_assert_int_eq(marv_path_init_polyline(&p, PX, PY, 4u), MARV_OK);
    ck_assert_double_eq_tol(marv_path_length(&p), 6.0, 1e-6);
    ck_assert_int_eq(marv_path_is_closed(&p), 0);
    ck_assert_int_eq(marv_path_eval(&p, MARV_R(1.0), &e), MARV_OK);
    ck_assert_double_eq_tol(e.x, 1.0, 1e-6);
    ck_assert_double_eq_tol(e.y, 0.0, 1e-6);
    ck_assert_double_eq_tol(e.tx, 1.0, 1e-6);
    ck_assert_double_eq_tol(e.kappa, 0.0, 1e-9);
    ck_assert_double_eq_tol(e.ds_dt, 1.0, 1e-9);
    /* At the corner waypoint: the tangent of the segment that starts there. */
    ck_assert_int_eq(marv_path_eval(&p, MARV_R(2.0), &e), MARV_OK);
    ck_assert_double_eq_tol(e.x, 2.0, 1e-6);
    ck_assert_double_eq_tol(e.y, 0.0, 1e-6);
    ck_assert_double_eq_tol(e.tx, 0.0, 1e-6);
    ck_assert_double_eq_tol(e.ty, 1.0, 1e-6);
    ck_assert_int_eq(marv_path_eval(&p, MARV_R(4.5), &e), MARV_OK);
    ck_assert_double_eq_tol(e.x, 1.5, 1e-6);
    ck_assert_double_eq_tol(e.y, 2.0, 1e-6);
    ck_assert_double_eq_tol(e.tx, -1.0, 1e-6);
    /* Clamped at the ends. */
    ck_assert_int_eq(marv_path_eval(&p, MARV_R(-3.0), &e), MARV_OK);
    ck_assert_double_eq_tol(e.x, 0.0, 1e-6);
    ck_assert_double_eq_tol(e.y, 0.0, 1e-6);
    ck_assert_double_eq_tol(e.tx, 1.0, 1e-6);
    ck_assert_int_eq(marv_path_eval(&p, MARV_R(60.0), &e), MARV_OK);
    ck_assert_double_eq_tol(e.x, 0.0, 1e-6);
    ck_assert_double_eq_tol(e.y, 2.0, 1e-6);
    ck_assert_double_eq_tol(e.tx, -1.0, 1e-6);
}
END_TEST

START_TEST(test_lem_length)
{
    marv_path p;
    const double lref = ref_lem_length(A_LEM);
    ck_assert_int_eq(marv_path_init_lemniscate(&p, MARV_R(2.0)), MARV_OK);
    ck_assert_double_eq_tol(marv_path_length(&p), lref, 1e-5 * lref);
    ck_assert_int_eq(marv_path_is_closed(&p), 1);
}
END_TEST

/* ---- closest point ------------------------------------------------------------------------ */

START_TEST(test_lem_closest_brute)
{
    marv_path p;
    marv_path_tracker tr;
    marv_path_result r;
    int k;
    ck_assert_int_eq(marv_path_init_lemniscate(&p, MARV_R(2.0)), MARV_OK);
    for (k = 0; k < 60; ++k) {
        const double qx = urand(-3.0, 3.0);
        const double qy = urand(-1.5, 1.5);
        double x, y;
        ck_assert_int_eq(marv_path_tracker_init(&tr, &p, NULL, (marv_real)qx, (marv_real)qy, &r),
                         MARV_OK);
        ck_assert_double_eq_tol(r.distance, brute_lem(A_LEM, qx, qy), 2e-5);
        ck_assert_int_eq(r.relocated, 1);
        /* the reported point is the curve at the reported t; distance and cross-track agree */
        ref_lem(A_LEM, r.t, &x, &y);
        ck_assert_double_eq_tol(r.pt.x, x, 1e-5);
        ck_assert_double_eq_tol(r.pt.y, y, 1e-5);
        ck_assert_double_eq_tol(r.distance, hypot(qx - x, qy - y), 1e-5);
        ck_assert_double_eq_tol(r.cross_track, (qy - y) * r.pt.tx - (qx - x) * r.pt.ty, 1e-5);
        ck_assert_double_eq_tol(fabs(r.cross_track), r.distance, 1e-4);
        ck_assert_double_eq_tol(r.progress, 0.0, 1e-9);
    }
}
END_TEST

START_TEST(test_circle_closest)
{
    marv_path p;
    marv_path_tracker tr;
    marv_path_result r;
    ck_assert_int_eq(marv_path_init_circle(&p, MARV_R(2.0)), MARV_OK);
    ck_assert_int_eq(marv_path_tracker_init(&tr, &p, NULL, MARV_R(3.0), MARV_R(3.0), &r), MARV_OK);
    ck_assert_double_eq_tol(r.t, M_PI / 4.0, 1e-6);
    ck_assert_double_eq_tol(r.distance, sqrt(18.0) - 2.0, 1e-5);
    ck_assert_double_eq_tol(r.cross_track, -(sqrt(18.0) - 2.0), 1e-5); /* outside = right */
    ck_assert_int_eq(marv_path_track(&tr, &p, MARV_R(0.0), MARV_R(-1.0), &r), MARV_OK);
    ck_assert_double_eq_tol(r.t, -M_PI / 2.0, 1e-6);
    ck_assert_double_eq_tol(r.cross_track, 1.0, 1e-5); /* inside = left (CCW) */
    /* the centre: every point is closest, the previous parameter is kept */
    ck_assert_int_eq(marv_path_track(&tr, &p, MARV_R(0.0), MARV_R(0.0), &r), MARV_OK);
    ck_assert_double_eq_tol(r.t, -M_PI / 2.0, 1e-6);
    ck_assert_double_eq_tol(r.distance, 2.0, 1e-6);
}
END_TEST

START_TEST(test_line_closest)
{
    marv_path p;
    marv_path_tracker tr;
    marv_path_result r;
    ck_assert_int_eq(marv_path_init_line(&p, MARV_R(1.0), MARV_R(1.0), MARV_R(1.0), MARV_R(1.0)),
                     MARV_OK);
    ck_assert_int_eq(marv_path_tracker_init(&tr, &p, NULL, MARV_R(3.0), MARV_R(1.0), &r), MARV_OK);
    /* projection of (2, 0) on (1,1)/sqrt2: s = sqrt2, foot (2, 2), q is right of the line */
    ck_assert_double_eq_tol(r.t, sqrt(2.0), 1e-6);
    ck_assert_double_eq_tol(r.pt.x, 2.0, 1e-6);
    ck_assert_double_eq_tol(r.pt.y, 2.0, 1e-6);
    ck_assert_double_eq_tol(r.cross_track, -sqrt(2.0), 1e-6);
    ck_assert_int_eq(marv_path_track(&tr, &p, MARV_R(-2.0), MARV_R(-1.0), &r), MARV_OK);
    /* (-3,-2) . (1,1)/sqrt2 = -5/sqrt2 */
    ck_assert_double_eq_tol(r.t, -5.0 / sqrt(2.0), 1e-5);
    ck_assert_double_eq_tol(r.progress, -5.0 / sqrt(2.0) - sqrt(2.0), 1e-5);
}
END_TEST

START_TEST(test_polyline_closest_brute)
{
    marv_path p;
    marv_path_tracker tr;
    marv_path_result r;
    int k;
    ck_assert_int_eq(marv_path_init_polyline(&p, PX, PY, 4u), MARV_OK);
    for (k = 0; k < 80; ++k) {
        const double qx = urand(-1.0, 3.0);
        const double qy = urand(-1.0, 3.0);
        ck_assert_int_eq(marv_path_tracker_init(&tr, &p, NULL, (marv_real)qx, (marv_real)qy, &r),
                         MARV_OK);
        ck_assert_double_eq_tol(r.distance, brute_poly(PXD, PYD, 4, qx, qy), 2e-4);
        ck_assert_double_eq_tol(r.distance, hypot(qx - r.pt.x, qy - r.pt.y), 1e-5);
    }
    /* outside the convex corner (2,0): the closest point is the corner itself */
    ck_assert_int_eq(marv_path_tracker_init(&tr, &p, NULL, MARV_R(3.0), MARV_R(-1.0), &r), MARV_OK);
    ck_assert_double_eq_tol(r.t, 2.0, 1e-5);
    ck_assert_double_eq_tol(r.distance, sqrt(2.0), 1e-5);
    ck_assert_int_eq(r.end, 0);
    /* beyond the ends: clamped, end flags */
    ck_assert_int_eq(marv_path_tracker_init(&tr, &p, NULL, MARV_R(-1.0), MARV_R(-0.5), &r), MARV_OK);
    ck_assert_double_eq_tol(r.t, 0.0, 1e-6);
    ck_assert_int_eq(r.end, -1);
    ck_assert_double_eq_tol(r.distance, hypot(1.0, 0.5), 1e-5);
    ck_assert_int_eq(marv_path_tracker_init(&tr, &p, NULL, MARV_R(-1.0), MARV_R(2.5), &r), MARV_OK);
    ck_assert_double_eq_tol(r.t, 6.0, 1e-5);
    ck_assert_int_eq(r.end, 1);
}
END_TEST

/* ---- tracking ---------------------------------------------------------------------------- */

/* A query moving along the lemniscate with a lateral offset (left normal), through the crossing
 * many times: the parameter moves continuously (never jumps lobes), no relocation, and the
 * progress equals laps x lap length (chord-sum quadrature). */
static void run_lem_laps(double offset, double dir)
{
    marv_path p;
    marv_path_tracker tr;
    marv_path_result r;
    const double lap = ref_lem_length(A_LEM);
    const int laps = 5;
    const int steps_per_lap = 300; /* ~3.5 cm per step at a = 2 */
    const double t_start = 0.3;
    double t_prev;
    int k;
    ck_assert_int_eq(marv_path_init_lemniscate(&p, MARV_R(2.0)), MARV_OK);
    for (k = 0; k <= laps * steps_per_lap; ++k) {
        const double tq = t_start + dir * 2.0 * M_PI * k / steps_per_lap;
        double x, y, dx, dy, n, qx, qy;
        ref_lem(A_LEM, tq, &x, &y);
        ref_lem_d1(A_LEM, tq, &dx, &dy);
        n = hypot(dx, dy);
        qx = x - offset * dy / n;
        qy = y + offset * dx / n;
        if (k == 0) {
            ck_assert_int_eq(
                marv_path_tracker_init(&tr, &p, NULL, (marv_real)qx, (marv_real)qy, &r), MARV_OK);
        } else {
            ck_assert_int_eq(marv_path_track(&tr, &p, (marv_real)qx, (marv_real)qy, &r), MARV_OK);
            ck_assert_int_eq(r.relocated, 0);
            /* continuous parameter: a small step, in the direction of motion */
            ck_assert(fabs(wrap(r.t - t_prev)) < 0.05);
        }
        /* the foot point of an offset point (|offset| < radius of curvature) is its own t */
        ck_assert_msg(fabs(wrap(r.t - tq)) < 2e-3, "step %d: t=%f expected %f", k, (double)r.t,
                      wrap(tq));
        ck_assert_double_eq_tol(r.cross_track, offset, 2e-4);
        t_prev = r.t;
    }
    ck_assert_double_eq_tol(r.progress, dir * laps * lap, 1e-3);
}

START_TEST(test_lem_track_crossing_on_path) { run_lem_laps(0.0, 1.0); }
END_TEST
START_TEST(test_lem_track_crossing_left) { run_lem_laps(0.15, 1.0); }
END_TEST
START_TEST(test_lem_track_crossing_right) { run_lem_laps(-0.15, 1.0); }
END_TEST
START_TEST(test_lem_track_crossing_backwards) { run_lem_laps(0.1, -1.0); }
END_TEST

/* At the crossing, a query on the OTHER branch (but close to its own) keeps its own branch. */
START_TEST(test_lem_no_lobe_jump_at_origin)
{
    marv_path p;
    marv_path_tracker tr;
    marv_path_result r;
    int k;
    ck_assert_int_eq(marv_path_init_lemniscate(&p, MARV_R(2.0)), MARV_OK);
    /* own branch through the origin at t = pi/2 heads (-1,-1)/sqrt2; the other one (t = -pi/2)
     * heads (1,-1)/sqrt2. Queries on the other branch, 0.1 m from the origin: distance 0 to the
     * other branch, ~0.1 m to the own branch. */
    ck_assert_int_eq(marv_path_tracker_init(&tr, &p, NULL, MARV_R(0.0), MARV_R(0.0), &r), MARV_OK);
    ck_assert_int_eq(marv_path_tracker_relocate(&tr, &p, MARV_R(-0.05), MARV_R(-0.05), &r),
                     MARV_OK);
    ck_assert_double_eq_tol(wrap(r.t - M_PI / 2.0), 0.0, 0.2);
    for (k = 0; k < 30; ++k) {
        const double s = 0.1 * sqrt(0.5);
        ck_assert_int_eq(marv_path_track(&tr, &p, (marv_real)s, (marv_real)(-s), &r), MARV_OK);
        ck_assert_double_eq_tol(wrap(r.t - M_PI / 2.0), 0.0, 0.2);
        ck_assert_int_eq(r.relocated, 0);
        ck_assert_double_eq_tol(r.distance, 0.1, 1e-3);
        ck_assert_int_eq(marv_path_track(&tr, &p, (marv_real)(-s), (marv_real)s, &r), MARV_OK);
        ck_assert_double_eq_tol(wrap(r.t - M_PI / 2.0), 0.0, 0.2);
        ck_assert_double_eq_tol(r.distance, 0.1, 1e-3);
    }
}
END_TEST

/* Criterion (a): a query jumping to the other end of the lemniscate is found again. */
START_TEST(test_lem_lost_boundary)
{
    marv_path p;
    marv_path_tracker tr;
    marv_path_result r;
    ck_assert_int_eq(marv_path_init_lemniscate(&p, MARV_R(2.0)), MARV_OK);
    ck_assert_int_eq(marv_path_tracker_init(&tr, &p, NULL, MARV_R(2.1), MARV_R(0.0), &r), MARV_OK);
    ck_assert_double_eq_tol(r.t, 0.0, 1e-4);
    ck_assert_int_eq(marv_path_track(&tr, &p, MARV_R(-2.2), MARV_R(0.0), &r), MARV_OK);
    ck_assert_int_eq(r.relocated, 1);
    ck_assert_double_eq_tol(fabs(wrap(r.t)), M_PI, 1e-3);
    ck_assert_double_eq_tol(r.distance, brute_lem(A_LEM, -2.2, 0.0), 1e-4);
    ck_assert_uint_eq(tr.n_global, 2u);
    /* progress: the jump is pi in t, counted the short way (half a lap either way) */
    ck_assert_double_eq_tol(fabs(r.progress), 0.5 * ref_lem_length(A_LEM), 1e-3);
}
END_TEST

/* Criterion (b): a better branch far away is taken at the periodic global check only. */
START_TEST(test_polyline_lost_check)
{
    static const marv_real ux[4] = {MARV_R(0.0), MARV_R(10.0), MARV_R(10.0), MARV_R(0.0)};
    static const marv_real uy[4] = {MARV_R(0.0), MARV_R(0.0), MARV_R(1.0), MARV_R(1.0)};
    marv_path p;
    marv_path_tracker tr;
    marv_path_tracker_config cfg;
    marv_path_result r;
    uint32_t k;
    ck_assert_int_eq(marv_path_init_polyline(&p, ux, uy, 4u), MARV_OK);
    marv_path_tracker_default_config(&cfg);
    cfg.check_period = 5u;
    ck_assert_int_eq(marv_path_tracker_init(&tr, &p, &cfg, MARV_R(5.0), MARV_R(-0.1), &r), MARV_OK);
    ck_assert_double_eq_tol(r.t, 5.0, 1e-5);
    /* query now near the return leg: the local search stays on the first leg (0.9 m away) */
    for (k = 1u; k < 5u; ++k) {
        ck_assert_int_eq(marv_path_track(&tr, &p, MARV_R(5.0), MARV_R(0.9), &r), MARV_OK);
        ck_assert_int_eq(r.relocated, 0);
        ck_assert_double_eq_tol(r.t, 5.0, 1e-5);
        ck_assert_double_eq_tol(r.distance, 0.9, 1e-5);
    }
    /* the 5th call runs the global check: 0.1 m < 0.5 x 0.9 m -> relocation */
    ck_assert_int_eq(marv_path_track(&tr, &p, MARV_R(5.0), MARV_R(0.9), &r), MARV_OK);
    ck_assert_int_eq(r.relocated, 1);
    ck_assert_double_eq_tol(r.t, 10.0 + 1.0 + 5.0, 1e-4);
    ck_assert_double_eq_tol(r.distance, 0.1, 1e-5);
    ck_assert_double_eq_tol(r.progress, 11.0, 1e-4);
}
END_TEST

/* Tracking around the corners of the polyline: progress = arc length of the foot point. */
START_TEST(test_polyline_track_corners)
{
    marv_path p;
    marv_path_tracker tr;
    marv_path_result r;
    int k;
    const int n = 600;
    ck_assert_int_eq(marv_path_init_polyline(&p, PX, PY, 4u), MARV_OK);
    for (k = 0; k <= n; ++k) {
        /* query 0.1 m to the left of the foot point at s (inside the corners) */
        const double s = 6.0 * k / n;
        double fx, fy, tx, ty;
        if (s < 2.0) {
            fx = s; fy = 0.0; tx = 1.0; ty = 0.0;
        } else if (s < 4.0) {
            fx = 2.0; fy = s - 2.0; tx = 0.0; ty = 1.0;
        } else {
            fx = 6.0 - s; fy = 2.0; tx = -1.0; ty = 0.0;
        }
        const double qx = fx - 0.1 * ty;
        const double qy = fy + 0.1 * tx;
        if (k == 0) {
            ck_assert_int_eq(
                marv_path_tracker_init(&tr, &p, NULL, (marv_real)qx, (marv_real)qy, &r), MARV_OK);
        } else {
            ck_assert_int_eq(marv_path_track(&tr, &p, (marv_real)qx, (marv_real)qy, &r), MARV_OK);
            ck_assert_int_eq(r.relocated, 0);
        }
        /* inside a corner within 0.1 m of it the foot jumps to the bisector: distance <= 0.1 */
        ck_assert(r.distance <= 0.1 + 1e-5);
        ck_assert_double_eq_tol(r.progress, r.t, 1e-4);
        if (fabs(s - 2.0) > 0.11 && fabs(s - 4.0) > 0.11) {
            ck_assert_double_eq_tol(r.t, s, 1e-4);
            ck_assert_double_eq_tol(r.cross_track, 0.1, 1e-5);
        }
    }
    ck_assert_double_eq_tol(r.progress, 6.0, 1e-4);
    ck_assert_int_eq(r.end, 1);
    /* beyond the end: stays clamped */
    ck_assert_int_eq(marv_path_track(&tr, &p, MARV_R(-0.5), MARV_R(2.0), &r), MARV_OK);
    ck_assert_double_eq_tol(r.t, 6.0, 1e-6);
    ck_assert_int_eq(r.end, 1);
}
END_TEST

START_TEST(test_circle_track_laps)
{
    marv_path p;
    marv_path_tracker tr;
    marv_path_result r;
    int k;
    const int n = 3 * 200;
    ck_assert_int_eq(marv_path_init_circle(&p, MARV_R(1.5)), MARV_OK);
    for (k = 0; k <= n; ++k) {
        const double t = 2.0 * M_PI * k / 200.0;
        const double qx = 1.7 * cos(t), qy = 1.7 * sin(t);
        if (k == 0) {
            ck_assert_int_eq(
                marv_path_tracker_init(&tr, &p, NULL, (marv_real)qx, (marv_real)qy, &r), MARV_OK);
        } else {
            ck_assert_int_eq(marv_path_track(&tr, &p, (marv_real)qx, (marv_real)qy, &r), MARV_OK);
        }
        ck_assert_double_eq_tol(wrap(r.t - t), 0.0, 1e-5);
        ck_assert_double_eq_tol(r.cross_track, -0.2, 1e-5);
    }
    ck_assert_double_eq_tol(r.progress, 3.0 * 2.0 * M_PI * 1.5, 1e-3);
}
END_TEST

/* ---- invalid parameters ------------------------------------------------------------------ */

START_TEST(test_invalid)
{
    marv_path p;
    marv_path q;
    marv_path_point e;
    marv_path_tracker tr;
    marv_path_tracker_config cfg;
    marv_path_result r;
    const marv_real nan = (marv_real)NAN;
    const marv_real inf = (marv_real)INFINITY;
    marv_real xs[MARV_PATH_MAX_POINTS + 1];
    marv_real ys[MARV_PATH_MAX_POINTS + 1];
    int k;
    for (k = 0; k <= MARV_PATH_MAX_POINTS; ++k) {
        xs[k] = (marv_real)k;
        ys[k] = MARV_R(0.0);
    }
    ck_assert_int_eq(marv_path_init_lemniscate(NULL, MARV_R(2.0)), MARV_E_NULL);
    ck_assert_int_eq(marv_path_init_lemniscate(&p, MARV_R(0.0)), MARV_PATH_E_A);
    ck_assert_int_eq(p.type, MARV_PATH_NONE);
    ck_assert_int_eq(marv_path_init_lemniscate(&p, MARV_R(-1.0)), MARV_PATH_E_A);
    ck_assert_int_eq(marv_path_init_lemniscate(&p, nan), MARV_PATH_E_NONFINITE);
    ck_assert_int_eq(marv_path_init_lemniscate(&p, inf), MARV_PATH_E_NONFINITE);
    ck_assert_int_eq(marv_path_init_circle(&p, MARV_R(0.0)), MARV_PATH_E_R);
    ck_assert_int_eq(marv_path_init_circle(&p, MARV_R(-2.0)), MARV_PATH_E_R);
    ck_assert_int_eq(marv_path_init_circle(&p, nan), MARV_PATH_E_NONFINITE);
    ck_assert_int_eq(marv_path_init_circle(NULL, MARV_R(1.0)), MARV_E_NULL);
    ck_assert_int_eq(marv_path_init_line(&p, MARV_R(0.0), MARV_R(0.0), MARV_R(0.0), MARV_R(0.0)),
                     MARV_PATH_E_ZERO_DIRECTION);
    ck_assert_int_eq(marv_path_init_line(&p, nan, MARV_R(0.0), MARV_R(1.0), MARV_R(0.0)),
                     MARV_PATH_E_NONFINITE);
    ck_assert_int_eq(marv_path_init_line(&p, MARV_R(0.0), MARV_R(0.0), inf, MARV_R(0.0)),
                     MARV_PATH_E_NONFINITE);
    ck_assert_int_eq(marv_path_init_line_heading(&p, MARV_R(0.0), MARV_R(0.0), nan),
                     MARV_PATH_E_NONFINITE);
    ck_assert_int_eq(marv_path_init_line(NULL, MARV_R(0.0), MARV_R(0.0), MARV_R(1.0), MARV_R(0.0)),
                     MARV_E_NULL);
    ck_assert_int_eq(marv_path_init_polyline(&p, xs, ys, 1u), MARV_PATH_E_FEW_POINTS);
    ck_assert_int_eq(marv_path_init_polyline(&p, xs, ys, 0u), MARV_PATH_E_FEW_POINTS);
    ck_assert_int_eq(marv_path_init_polyline(&p, xs, ys, MARV_PATH_MAX_POINTS + 1u),
                     MARV_PATH_E_MANY_POINTS);
    ck_assert_int_eq(marv_path_init_polyline(&p, xs, ys, MARV_PATH_MAX_POINTS), MARV_OK);
    ck_assert_double_eq_tol(marv_path_length(&p), MARV_PATH_MAX_POINTS - 1, 1e-5);
    ck_assert_int_eq(marv_path_init_polyline(&p, NULL, ys, 3u), MARV_E_NULL);
    ck_assert_int_eq(marv_path_init_polyline(&p, xs, NULL, 3u), MARV_E_NULL);
    xs[2] = xs[1]; /* duplicate consecutive waypoint */
    ck_assert_int_eq(marv_path_init_polyline(&p, xs, ys, 4u), MARV_PATH_E_ZERO_SEGMENT);
    xs[2] = nan;
    ck_assert_int_eq(marv_path_init_polyline(&p, xs, ys, 4u), MARV_PATH_E_NONFINITE);
    xs[2] = MARV_R(2.0);

    /* evaluation */
    ck_assert_int_eq(marv_path_eval(&p, MARV_R(0.0), &e), MARV_PATH_E_TYPE); /* p is invalid */
    ck_assert_double_eq_tol(marv_path_length(&p), 0.0, 1e-9);
    ck_assert_int_eq(marv_path_init_circle(&p, MARV_R(1.0)), MARV_OK);
    ck_assert_int_eq(marv_path_eval(&p, nan, &e), MARV_PATH_E_NONFINITE);
    ck_assert_int_eq(marv_path_eval(&p, inf, &e), MARV_PATH_E_NONFINITE);
    ck_assert_int_eq(marv_path_eval(NULL, MARV_R(0.0), &e), MARV_E_NULL);
    ck_assert_int_eq(marv_path_eval(&p, MARV_R(0.0), NULL), MARV_E_NULL);

    /* tracker */
    marv_path_tracker_default_config(&cfg);
    cfg.window_s = MARV_R(0.0);
    ck_assert_int_eq(marv_path_tracker_init(&tr, &p, &cfg, MARV_R(1.0), MARV_R(0.0), &r),
                     MARV_PATH_E_WINDOW);
    cfg.window_s = nan;
    ck_assert_int_eq(marv_path_tracker_init(&tr, &p, &cfg, MARV_R(1.0), MARV_R(0.0), &r),
                     MARV_PATH_E_WINDOW);
    marv_path_tracker_default_config(&cfg);
    cfg.lost_distance = MARV_R(-1.0);
    ck_assert_int_eq(marv_path_tracker_init(&tr, &p, &cfg, MARV_R(1.0), MARV_R(0.0), &r),
                     MARV_PATH_E_LOST_DISTANCE);
    cfg.lost_distance = inf;
    ck_assert_int_eq(marv_path_tracker_init(&tr, &p, &cfg, MARV_R(1.0), MARV_R(0.0), &r),
                     MARV_PATH_E_LOST_DISTANCE);
    ck_assert_int_eq(marv_path_tracker_init(&tr, &p, NULL, nan, MARV_R(0.0), &r),
                     MARV_PATH_E_NONFINITE);
    ck_assert_int_eq(marv_path_tracker_init(NULL, &p, NULL, MARV_R(1.0), MARV_R(0.0), &r),
                     MARV_E_NULL);
    ck_assert_int_eq(marv_path_tracker_init(&tr, NULL, NULL, MARV_R(1.0), MARV_R(0.0), &r),
                     MARV_E_NULL);
    q.type = MARV_PATH_NONE;
    ck_assert_int_eq(marv_path_tracker_init(&tr, &q, NULL, MARV_R(1.0), MARV_R(0.0), &r),
                     MARV_PATH_E_TYPE);
    /* a tracker never initialised */
    tr.type = MARV_PATH_NONE;
    ck_assert_int_eq(marv_path_track(&tr, &p, MARV_R(1.0), MARV_R(0.0), &r), MARV_PATH_E_TRACKER);
    ck_assert_int_eq(marv_path_tracker_init(&tr, &p, NULL, MARV_R(1.0), MARV_R(0.0), NULL), MARV_OK);
    ck_assert_int_eq(marv_path_track(&tr, &p, MARV_R(1.0), inf, &r), MARV_PATH_E_NONFINITE);
    ck_assert_int_eq(marv_path_track(&tr, NULL, MARV_R(1.0), MARV_R(0.0), &r), MARV_E_NULL);
    ck_assert_int_eq(marv_path_track(NULL, &p, MARV_R(1.0), MARV_R(0.0), &r), MARV_E_NULL);
    ck_assert_int_eq(marv_path_track(&tr, &p, MARV_R(1.0), MARV_R(0.0), NULL), MARV_OK);
    /* tracker initialised on a circle, used with a lemniscate */
    ck_assert_int_eq(marv_path_init_lemniscate(&q, MARV_R(2.0)), MARV_OK);
    ck_assert_int_eq(marv_path_track(&tr, &q, MARV_R(1.0), MARV_R(0.0), &r), MARV_PATH_E_TRACKER);
    ck_assert_int_eq(marv_path_tracker_relocate(&tr, &q, MARV_R(1.0), MARV_R(0.0), &r),
                     MARV_PATH_E_TRACKER);
    q.type = MARV_PATH_NONE;
    ck_assert_int_eq(marv_path_track(&tr, &q, MARV_R(1.0), MARV_R(0.0), &r), MARV_PATH_E_TYPE);
}
END_TEST

static Suite *path_suite(void)
{
    Suite *s = suite_create("marv_path");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, test_lem_points_hand);
    tcase_add_test(tc, test_lem_tangent_numeric);
    tcase_add_test(tc, test_lem_speed_identity);
    tcase_add_test(tc, test_lem_curvature);
    tcase_add_test(tc, test_circle_eval);
    tcase_add_test(tc, test_line_eval);
    tcase_add_test(tc, test_polyline_eval);
    tcase_add_test(tc, test_lem_length);
    tcase_add_test(tc, test_lem_closest_brute);
    tcase_add_test(tc, test_circle_closest);
    tcase_add_test(tc, test_line_closest);
    tcase_add_test(tc, test_polyline_closest_brute);
    tcase_add_test(tc, test_lem_track_crossing_on_path);
    tcase_add_test(tc, test_lem_track_crossing_left);
    tcase_add_test(tc, test_lem_track_crossing_right);
    tcase_add_test(tc, test_lem_track_crossing_backwards);
    tcase_add_test(tc, test_lem_no_lobe_jump_at_origin);
    tcase_add_test(tc, test_lem_lost_boundary);
    tcase_add_test(tc, test_polyline_lost_check);
    tcase_add_test(tc, test_polyline_track_corners);
    tcase_add_test(tc, test_circle_track_laps);
    tcase_add_test(tc, test_invalid);
    suite_add_tcase(s, tc);
    return s;
}

int main(void)
{
    int failed;
    SRunner *sr = srunner_create(path_suite());
    srunner_run_all(sr, CK_NORMAL);
    failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return (failed == 0) ? EXIT_SUCCESS : EXIT_FAILURE;
}
