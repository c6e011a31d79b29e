/* Plant simulator against independent facts: analytic solutions of eq. 12, symmetry of
 * straight reversing, steady-state circles, geometry of the chain, convergence of RK4. */
#include <check.h>
#include <math.h>
#include <stdlib.h>

#include "marv_sim/plant.h"

static const double TH1 = 0.23882, TH2 = 0.23938, TH3 = 0.0038418, TH4 = 0.9435,
                    TH5 = -0.007849, TH6 = 0.92249;

static void make(marv_sim_plant *pl, int n, int limits)
{
    marv_sim_plant_params p;
    marv_sim_plant_params_default_n(&p, n);
    p.u_limit_enabled = limits;
    p.w_limit_enabled = limits;
    ck_assert_int_eq(marv_sim_plant_init(pl, &p), MARV_SIM_OK);
}

START_TEST(test_defaults_are_paper_values)
{
    marv_sim_plant_params p;
    marv_sim_plant_params_default(&p);
    ck_assert_int_eq(p.n_trailers, 2);
    ck_assert_double_eq(p.theta[0], 0.23882);
    ck_assert_double_eq(p.theta[1], 0.23938);
    ck_assert_double_eq(p.theta[2], 0.0038418);
    ck_assert_double_eq(p.theta[3], 0.9435);
    ck_assert_double_eq(p.theta[4], -0.007849);
    ck_assert_double_eq(p.theta[5], 0.92249);
    ck_assert_double_eq(p.L[1], 0.455);
    ck_assert_double_eq(p.L[2], 0.455);
    ck_assert_double_eq(p.Lh[0], 0.30);
    ck_assert_double_eq(p.Lh[1], 0.28);
    ck_assert_double_eq(p.b, 0.20);
    ck_assert_double_eq(p.track, 0.33);
    ck_assert_double_eq(p.wheel_radius, 0.0975);
    ck_assert_double_eq(p.u_limit, 0.75);
    ck_assert_double_eq_tol(p.w_limit, 1.7453292519943295, 1e-15); /* 100 deg/s */
    ck_assert_double_eq(p.rk4_dt, 0.001);
    ck_assert_double_eq_tol(p.jackknife_threshold, 1.5707963267948966, 1e-15);
    ck_assert_int_eq(marv_sim_plant_params_validate(&p), MARV_SIM_OK);
}
END_TEST

START_TEST(test_validation_codes)
{
    marv_sim_plant_params p;
    marv_sim_plant pl;
    ck_assert_int_eq(marv_sim_plant_params_validate(NULL), MARV_SIM_E_NULL);
#define BAD(stmt, code)                                                 \
    do {                                                                \
        marv_sim_plant_params_default(&p);                              \
        stmt;                                                           \
        ck_assert_int_eq(marv_sim_plant_params_validate(&p), code);     \
        ck_assert_int_eq(marv_sim_plant_init(&pl, &p), code);           \
    } while (0)
    BAD(p.n_trailers = 0, MARV_SIM_E_N_TRAILERS);
    BAD(p.n_trailers = 5, MARV_SIM_E_N_TRAILERS);
    BAD(p.theta[0] = 0.0, MARV_SIM_E_THETA);
    BAD(p.theta[1] = -1.0, MARV_SIM_E_THETA);
    BAD(p.theta[4] = NAN, MARV_SIM_E_THETA);
    BAD(p.L[2] = 0.0, MARV_SIM_E_L);
    BAD(p.Lh[1] = -0.01, MARV_SIM_E_LH);
    BAD(p.b = -0.1, MARV_SIM_E_B);
    BAD(p.track = 0.0, MARV_SIM_E_TRACK);
    BAD(p.wheel_radius = INFINITY, MARV_SIM_E_WHEEL_RADIUS);
    BAD(p.u_limit = 0.0, MARV_SIM_E_U_LIMIT);
    BAD(p.w_limit = -1.0, MARV_SIM_E_W_LIMIT);
    BAD(p.rk4_dt = 0.0, MARV_SIM_E_RK4_DT);
    BAD(p.rk4_dt = 0.2, MARV_SIM_E_RK4_DT);
    BAD(p.jackknife_threshold = 0.0, MARV_SIM_E_JACKKNIFE);
    BAD(p.jackknife_threshold = 4.0, MARV_SIM_E_JACKKNIFE);
#undef BAD
    /* A disabled limit's value is not checked; Lh[N] (unused) is not checked. */
    marv_sim_plant_params_default(&p);
    p.u_limit_enabled = 0;
    p.u_limit = -5.0;
    p.Lh[2] = -1.0;
    ck_assert_int_eq(marv_sim_plant_params_validate(&p), MARV_SIM_OK);
    /* Step errors. */
    make(&pl, 2, 1);
    ck_assert_int_eq(marv_sim_plant_step(&pl, 0.1, 0.0, 0.0), MARV_SIM_E_DT);
    ck_assert_int_eq(marv_sim_plant_step(&pl, 0.1, 0.0, -1.0), MARV_SIM_E_DT);
    ck_assert_int_eq(marv_sim_plant_step(&pl, NAN, 0.0, 0.1), MARV_SIM_E_NONFINITE);
    ck_assert_int_eq(marv_sim_plant_step(NULL, 0.0, 0.0, 0.1), MARV_SIM_E_NULL);
    ck_assert_str_ne(marv_sim_strerror(MARV_SIM_E_DT), "unknown error code");
}
END_TEST

/* Straight reversing from an aligned chain: by symmetry no hitch angle can appear. */
START_TEST(test_straight_reversing_keeps_gamma_zero)
{
    marv_sim_plant pl;
    marv_sim_plant_output o;
    int k, i, n = _i + 1;
    double heading = 0.7;
    double xc0, yc0, dist;
    make(&pl, n, 1);
    ck_assert_int_eq(marv_sim_plant_set_from_control_point(&pl, 1.0, -2.0, heading, NULL), 0);
    marv_sim_plant_get_output(&pl, &o);
    xc0 = o.xc;
    yc0 = o.yc;
    for (k = 0; k < 300; ++k) { /* 30 s */
        ck_assert_int_eq(marv_sim_plant_step(&pl, -0.3, 0.0, 0.1), 0);
    }
    marv_sim_plant_get_output(&pl, &o);
    for (i = 1; i <= n; ++i) {
        ck_assert_double_eq_tol(o.gamma[i], 0.0, 1e-12);
    }
    for (i = 0; i <= n; ++i) {
        ck_assert_double_eq_tol(o.psi[i], heading, 1e-12);
        ck_assert_double_eq_tol(o.w[i], 0.0, 1e-12);
    }
    /* The control point moved backwards along the heading line only. */
    dist = (o.xc - xc0) * cos(heading) + (o.yc - yc0) * sin(heading);
    ck_assert_double_eq_tol(-(o.xc - xc0) * sin(heading) + (o.yc - yc0) * cos(heading), 0.0,
                            1e-12);
    ck_assert(dist < -8.0);
    /* Travelled distance = integral of u(t) = u_ss (t - tau (1 - exp(-t / tau))) with
     * u_ss = u_ref / theta4, tau = theta1 / theta4 (w = 0 throughout). */
    {
        double tau = TH1 / TH4, uss = -0.3 / TH4, t = 30.0;
        ck_assert_double_eq_tol(dist, uss * (t - tau * (1.0 - exp(-t / tau))), 1e-9);
    }
    ck_assert_int_eq(pl.jackknifed, 0);
}
END_TEST

/* Zero command, w = 0: u(t) = u(0) exp(-theta4 / theta1 t). */
START_TEST(test_speed_decay_analytic)
{
    marv_sim_plant pl;
    marv_sim_plant_state s = {0};
    int k;
    make(&pl, 2, 1);
    s.u0 = 0.5;
    ck_assert_int_eq(marv_sim_plant_set_state(&pl, &s, 0.0), 0);
    for (k = 1; k <= 50; ++k) {
        double t = 0.1 * k;
        ck_assert_int_eq(marv_sim_plant_step(&pl, 0.0, 0.0, 0.1), 0);
        ck_assert_double_eq_tol(pl.s.u0, 0.5 * exp(-TH4 / TH1 * t), 1e-12);
        ck_assert_double_eq_tol(pl.s.w0, 0.0, 1e-15);
        /* x0 = u0 tau (1 - exp(-t / tau)) */
        ck_assert_double_eq_tol(pl.s.x0, 0.5 * TH1 / TH4 * (1.0 - exp(-TH4 / TH1 * t)), 1e-12);
        ck_assert_double_eq_tol(pl.t, t, 1e-12);
    }
}
END_TEST

/* w decays with rate (theta5 u + theta6) / theta2 when u is held... check w alone via the
 * linearisation at u = 0: with u(0) = 0 and small w(0) the u excitation is O(w^2). */
START_TEST(test_turn_rate_decay)
{
    marv_sim_plant pl;
    marv_sim_plant_state s = {0};
    make(&pl, 1, 1);
    s.w0 = 1e-4;
    ck_assert_int_eq(marv_sim_plant_set_state(&pl, &s, 0.0), 0);
    ck_assert_int_eq(marv_sim_plant_step(&pl, 0.0, 0.0, 1.0), 0);
    ck_assert_double_eq_tol(pl.s.w0, 1e-4 * exp(-TH6 / TH2 * 1.0), 1e-12);
}
END_TEST

START_TEST(test_steady_state_speed)
{
    marv_sim_plant pl;
    int k;
    make(&pl, 2, 0);
    for (k = 0; k < 200; ++k) { /* 20 s >> tau = 0.25 s */
        ck_assert_int_eq(marv_sim_plant_step(&pl, -0.3, 0.0, 0.1), 0);
    }
    ck_assert_double_eq_tol(pl.s.u0, -0.3 / TH4, 1e-12);
}
END_TEST

/* Coupled steady state: u = (u_ref + theta3 w^2) / theta4, w = w_ref / (theta5 u + theta6). */
START_TEST(test_steady_state_coupled)
{
    marv_sim_plant pl;
    int k;
    double u = 0.0, w = 0.0;
    const double ur = 0.4, wr = 0.8;
    make(&pl, 1, 0);
    for (k = 0; k < 300; ++k) {
        ck_assert_int_eq(marv_sim_plant_step(&pl, ur, wr, 0.1), 0);
    }
    for (k = 0; k < 200; ++k) { /* fixed-point iteration, contraction */
        u = (ur + TH3 * w * w) / TH4;
        w = wr / (TH5 * u + TH6);
    }
    ck_assert_double_eq_tol(pl.s.u0, u, 1e-10);
    ck_assert_double_eq_tol(pl.s.w0, w, 1e-10);
}
END_TEST

START_TEST(test_drive_saturation)
{
    marv_sim_plant pl;
    marv_sim_plant_params p;
    double u, w;
    int k;
    marv_sim_plant_params_default(&p);
    marv_sim_plant_saturate(&p, 2.0, -5.0, &u, &w);
    ck_assert_double_eq(u, 0.75);
    ck_assert_double_eq_tol(w, -100.0 * MARV_SIM_PI / 180.0, 1e-15);
    marv_sim_plant_saturate(&p, -0.2, 0.5, &u, &w);
    ck_assert_double_eq(u, -0.2);
    ck_assert_double_eq(w, 0.5);
    p.u_limit_enabled = 0;
    p.w_limit_enabled = 0;
    marv_sim_plant_saturate(&p, 2.0, -5.0, &u, &w);
    ck_assert_double_eq(u, 2.0);
    ck_assert_double_eq(w, -5.0);
    /* In the plant: steady u is u_limit / theta4. */
    make(&pl, 1, 1);
    for (k = 0; k < 200; ++k) {
        ck_assert_int_eq(marv_sim_plant_step(&pl, -3.0, 0.0, 0.1), 0);
    }
    ck_assert_double_eq(pl.u_cmd, -0.75);
    ck_assert_double_eq_tol(pl.s.u0, -0.75 / TH4, 1e-12);
}
END_TEST

/* Single trailer steady hitch angle: u0 sin g - w0 Lh cos g = w0 L, solved by bisection. */
static double solve_steady_gamma(double u, double w, double lh, double l)
{
    double lo = -1.5, hi = 1.5;
    int k;
    /* f is increasing in g for u > 0 on (-pi/2, pi/2) with w small enough */
    for (k = 0; k < 200; ++k) {
        double mid = 0.5 * (lo + hi);
        double f = u * sin(mid) - w * lh * cos(mid) - w * l;
        if (f > 0.0) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    return 0.5 * (lo + hi);
}

/* Commands that hold (u0, w0) exactly (the steady state of eq. 12). */
static void steady_refs(double u, double w, double *ur, double *wr)
{
    *ur = TH4 * u - TH3 * w * w;
    *wr = (TH5 * u + TH6) * w;
}

START_TEST(test_circle_steady_hitch_angles)
{
    marv_sim_plant pl;
    marv_sim_plant_state s = {0};
    marv_sim_plant_output o;
    const double u = 0.3, w = 0.25; /* tractor radius R0 = 1.2 m, forward (stable) */
    double ur, wr, g1, g2, u1, cx, cy, r0;
    int k, i;
    make(&pl, 2, 0);
    s.u0 = u;
    s.w0 = w;
    ck_assert_int_eq(marv_sim_plant_set_state(&pl, &s, 0.0), 0);
    steady_refs(u, w, &ur, &wr);
    for (k = 0; k < 1500; ++k) { /* 150 s */
        ck_assert_int_eq(marv_sim_plant_step(&pl, ur, wr, 0.1), 0);
    }
    ck_assert_double_eq_tol(pl.s.u0, u, 1e-12);
    ck_assert_double_eq_tol(pl.s.w0, w, 1e-12);
    g1 = solve_steady_gamma(u, w, 0.30, 0.455);
    u1 = u * cos(g1) + w * 0.30 * sin(g1); /* trailer 1 turns at w as well */
    g2 = solve_steady_gamma(u1, w, 0.28, 0.455);
    marv_sim_plant_get_output(&pl, &o);
    ck_assert_double_eq_tol(o.gamma[1], g1, 1e-8);
    ck_assert_double_eq_tol(o.gamma[2], g2, 1e-8);
    /* Geometry: all axle midpoints on circles about the tractor's centre, with
     * R_i^2 = R_{i-1}^2 + Lh_{i-1}^2 - L_i^2 (hitch-to-axle segment tangent to circle i). */
    r0 = u / w;
    cx = o.x[0] - r0 * sin(o.psi[0]);
    cy = o.y[0] + r0 * cos(o.psi[0]);
    {
        double r = r0;
        const double lh[2] = {0.30, 0.28}, l[2] = {0.455, 0.455};
        for (i = 1; i <= 2; ++i) {
            r = sqrt(r * r + lh[i - 1] * lh[i - 1] - l[i - 1] * l[i - 1]);
            ck_assert_double_eq_tol(hypot(o.x[i] - cx, o.y[i] - cy), r, 1e-8);
            ck_assert_double_eq_tol(o.w[i], w, 1e-8);
        }
    }
}
END_TEST

/* On-axle single trailer (Lh = 0): closed form sin g = w L / u. */
START_TEST(test_on_axle_steady_angle)
{
    marv_sim_plant pl;
    marv_sim_plant_params p;
    marv_sim_plant_state s = {0};
    double ur, wr;
    int k;
    marv_sim_plant_params_default_n(&p, 1);
    p.Lh[0] = 0.0;
    p.u_limit_enabled = 0;
    p.w_limit_enabled = 0;
    ck_assert_int_eq(marv_sim_plant_init(&pl, &p), 0);
    s.u0 = 0.4;
    s.w0 = 0.3;
    ck_assert_int_eq(marv_sim_plant_set_state(&pl, &s, 0.0), 0);
    steady_refs(0.4, 0.3, &ur, &wr);
    for (k = 0; k < 1000; ++k) {
        ck_assert_int_eq(marv_sim_plant_step(&pl, ur, wr, 0.1), 0);
    }
    ck_assert_double_eq_tol(pl.s.gamma[1], asin(0.3 * 0.455 / 0.4), 1e-9);
}
END_TEST

/* Commands of a curving manoeuvre, piecewise constant over 0.1 s. */
static void manoeuvre(marv_sim_plant *pl, double sign, double seconds)
{
    int k, steps = (int)(seconds * 10.0 + 0.5);
    for (k = 0; k < steps; ++k) {
        double t = 0.1 * k;
        ck_assert_int_eq(marv_sim_plant_step(pl, sign * 0.3, 0.15 + 0.3 * sin(0.2 * t), 0.1), 0);
    }
}

/* _i = 0: forward (stable); _i = 1: reversing open loop, which folds the chain (gamma1 passes
 * 90 deg; the equations stay smooth, so the integrator must still converge). */
START_TEST(test_rk4_1khz_vs_4khz)
{
    marv_sim_plant a, b;
    marv_sim_plant_params p;
    marv_sim_plant_output oa, ob;
    int i;
    double sign = _i == 0 ? 1.0 : -1.0;
    double seconds = 60.0;
    marv_sim_plant_params_default(&p);
    p.jackknife_threshold = MARV_SIM_PI;
    ck_assert_int_eq(marv_sim_plant_init(&a, &p), 0);
    p.rk4_dt = 0.00025;
    ck_assert_int_eq(marv_sim_plant_init(&b, &p), 0);
    manoeuvre(&a, sign, seconds);
    manoeuvre(&b, sign, seconds);
    marv_sim_plant_get_output(&a, &oa);
    marv_sim_plant_get_output(&b, &ob);
    for (i = 0; i <= 2; ++i) {
        ck_assert_double_lt(hypot(oa.x[i] - ob.x[i], oa.y[i] - ob.y[i]), 1e-3);
    }
    ck_assert_double_lt(hypot(oa.xc - ob.xc, oa.yc - ob.yc), 1e-3);
    /* and the manoeuvre really curves (more than a full turn of the tractor) */
    ck_assert_double_gt(fabs(oa.psi[0]), 2.0 * MARV_SIM_PI);
}
END_TEST

/* One step of 0.1 s is the same as 100 steps of 1 ms (held command, equal sub-steps). */
START_TEST(test_step_subdivision)
{
    marv_sim_plant a, b;
    int k;
    make(&a, 2, 1);
    make(&b, 2, 1);
    ck_assert_int_eq(marv_sim_plant_step(&a, 0.3, 0.5, 0.1), 0);
    for (k = 0; k < 100; ++k) {
        ck_assert_int_eq(marv_sim_plant_step(&b, 0.3, 0.5, 0.001), 0);
    }
    ck_assert_double_eq_tol(a.s.x0, b.s.x0, 1e-14);
    ck_assert_double_eq_tol(a.s.gamma[1], b.s.gamma[1], 1e-14);
    ck_assert_double_eq_tol(a.t, 0.1, 1e-15);
    ck_assert_double_eq_tol(b.t, 0.1, 1e-12);
}
END_TEST

/* Control point -> tractor -> control point, and the aligned case by hand. */
START_TEST(test_control_point_round_trip)
{
    marv_sim_plant pl;
    marv_sim_plant_output o;
    double g[MARV_SIM_MAX_ELEMENTS] = {0.0, 0.3, -0.5, 0.2, -0.1};
    int n, i;
    for (n = 1; n <= MARV_SIM_MAX_TRAILERS; ++n) {
        make(&pl, n, 1);
        ck_assert_int_eq(marv_sim_plant_set_from_control_point(&pl, 2.0, 0.5, -1.2, g), 0);
        marv_sim_plant_get_output(&pl, &o);
        ck_assert_double_eq_tol(o.xc, 2.0, 1e-12);
        ck_assert_double_eq_tol(o.yc, 0.5, 1e-12);
        ck_assert_double_eq_tol(o.psi[n], -1.2, 1e-12);
        for (i = 1; i <= n; ++i) {
            ck_assert_double_eq_tol(o.gamma[i], g[i], 1e-15);
            ck_assert_double_eq_tol(o.psi[i - 1] - o.psi[i], g[i], 1e-12);
            /* hitch i is L[i] ahead of axle i and Lh[i-1] behind axle i-1 */
            ck_assert_double_eq_tol(hypot(o.hitch_x[i] - o.x[i], o.hitch_y[i] - o.y[i]), 0.455,
                                    1e-12);
            ck_assert_double_eq_tol(hypot(o.hitch_x[i] - o.x[i - 1],
                                          o.hitch_y[i] - o.y[i - 1]),
                                    i == 1 ? 0.30 : 0.28, 1e-12);
        }
        ck_assert_double_eq_tol(hypot(o.xc - o.x[n], o.yc - o.y[n]), 0.20, 1e-12);
    }
    /* Paper chain aligned, heading -90 deg at (2, 0): tractor is straight "ahead" (-y) by
     * b + L2 + L1_0 + L1 + L0 = 0.20 + 0.455 + 0.28 + 0.455 + 0.30 = 1.69 m. */
    make(&pl, 2, 1);
    ck_assert_int_eq(marv_sim_plant_set_from_control_point(&pl, 2.0, 0.0, -MARV_SIM_PI / 2,
                                                           NULL), 0);
    ck_assert_double_eq_tol(pl.s.x0, 2.0, 1e-12);
    ck_assert_double_eq_tol(pl.s.y0, -1.69, 1e-12);
    ck_assert_double_eq_tol(pl.s.psi0, -MARV_SIM_PI / 2, 1e-15);
    ck_assert_double_eq(pl.s.u0, 0.0);
    ck_assert_double_eq(pl.t, 0.0);
}
END_TEST

/* A right angle on hitch 1: the tractor's axle sits sideways of the hitch. */
START_TEST(test_control_point_right_angle)
{
    marv_sim_plant pl;
    double g[MARV_SIM_MAX_ELEMENTS] = {0.0, MARV_SIM_PI / 2};
    make(&pl, 1, 1);
    /* psi1 = 0: axle 1 at (0.2, 0), hitch at (0.655, 0); psi0 = pi/2: axle 0 is 0.30 m in +y */
    ck_assert_int_eq(marv_sim_plant_set_from_control_point(&pl, 0.0, 0.0, 0.0, g), 0);
    ck_assert_double_eq_tol(pl.s.x0, 0.655, 1e-12);
    ck_assert_double_eq_tol(pl.s.y0, 0.30, 1e-12);
    ck_assert_int_eq(pl.jackknifed, 1); /* |gamma| >= 90 deg at t = 0 */
    ck_assert_double_eq(pl.jackknife_time, 0.0);
}
END_TEST

START_TEST(test_jackknife_flag)
{
    marv_sim_plant pl;
    marv_sim_plant_params p;
    double g[MARV_SIM_MAX_ELEMENTS] = {0.0, 0.0, 0.0};
    int k;
    make(&pl, 2, 1);
    g[2] = 89.9 * MARV_SIM_PI / 180.0;
    ck_assert_int_eq(marv_sim_plant_set_from_control_point(&pl, 0.0, 0.0, 0.0, g), 0);
    ck_assert_int_eq(marv_sim_plant_jackknife_now(&pl), 0);
    ck_assert_int_eq(pl.jackknifed, 0);
    g[2] = -90.0 * MARV_SIM_PI / 180.0;
    ck_assert_int_eq(marv_sim_plant_set_from_control_point(&pl, 0.0, 0.0, 0.0, g), 0);
    ck_assert_int_eq(marv_sim_plant_jackknife_now(&pl), 1);
    ck_assert_int_eq(pl.jackknife_hitch, 2);
    /* Reversing from a small angle is unstable: jackknife is reached and latched. */
    g[2] = 0.0;
    g[1] = 0.05;
    ck_assert_int_eq(marv_sim_plant_set_from_control_point(&pl, 0.0, 0.0, 0.0, g), 0);
    for (k = 0; k < 600 && !pl.jackknifed; ++k) {
        ck_assert_int_eq(marv_sim_plant_step(&pl, -0.3, 0.0, 0.1), 0);
    }
    ck_assert_int_eq(pl.jackknifed, 1);
    ck_assert_double_gt(pl.jackknife_time, 0.0);
    ck_assert_double_le(pl.jackknife_time, pl.t);
    ck_assert_double_gt(pl.jackknife_time, pl.t - 0.1 - 1e-9);
    /* Latched: stays set after the angle shrinks again (forward driving straightens). */
    for (k = 0; k < 400; ++k) {
        ck_assert_int_eq(marv_sim_plant_step(&pl, 0.3, 0.0, 0.1), 0);
    }
    ck_assert_int_eq(pl.jackknifed, 1);
    /* Configurable threshold. */
    marv_sim_plant_params_default(&p);
    p.jackknife_threshold = 30.0 * MARV_SIM_PI / 180.0;
    ck_assert_int_eq(marv_sim_plant_init(&pl, &p), 0);
    g[1] = 0.0;
    g[2] = 31.0 * MARV_SIM_PI / 180.0;
    ck_assert_int_eq(marv_sim_plant_set_from_control_point(&pl, 0.0, 0.0, 0.0, g), 0);
    ck_assert_int_eq(pl.jackknifed, 1);
}
END_TEST

START_TEST(test_wheel_speeds_and_velocities)
{
    marv_sim_plant pl;
    marv_sim_plant_state s = {0};
    marv_sim_plant_output o;
    make(&pl, 2, 1);
    s.u0 = 0.2;
    s.w0 = 0.5;
    s.gamma[1] = 0.3;
    s.gamma[2] = -0.2;
    ck_assert_int_eq(marv_sim_plant_set_state(&pl, &s, 0.0), 0);
    marv_sim_plant_get_output(&pl, &o);
    ck_assert_double_eq_tol(o.wheel_left, 0.2 - 0.5 * 0.165, 1e-15);
    ck_assert_double_eq_tol(o.wheel_right, 0.2 + 0.5 * 0.165, 1e-15);
    /* Hitch 1 velocity from the tractor equals its velocity from trailer 1 (rigid bodies). */
    {
        double hx_dot_0 = o.u[0] * cos(o.psi[0]) + o.w[0] * 0.30 * sin(o.psi[0]);
        double hy_dot_0 = o.u[0] * sin(o.psi[0]) - o.w[0] * 0.30 * cos(o.psi[0]);
        double hx_dot_1 = o.u[1] * cos(o.psi[1]) - o.w[1] * 0.455 * sin(o.psi[1]);
        double hy_dot_1 = o.u[1] * sin(o.psi[1]) + o.w[1] * 0.455 * cos(o.psi[1]);
        ck_assert_double_eq_tol(hx_dot_0, hx_dot_1, 1e-14);
        ck_assert_double_eq_tol(hy_dot_0, hy_dot_1, 1e-14);
    }
    /* The wheel travel integrates the wheel speeds. */
    ck_assert_int_eq(marv_sim_plant_step(&pl, 0.0, 0.0, 0.001), 0);
    ck_assert_double_eq_tol(pl.s.wheel_travel[0], 0.001 * (0.2 - 0.5 * 0.165), 1e-6);
}
END_TEST

/* Nonholonomic constraint: finite differences of the simulated trailer axle positions have
 * no lateral component (independent of the way the model is written). */
START_TEST(test_trailer_no_side_slip)
{
    marv_sim_plant pl;
    marv_sim_plant_output o1, o2;
    double dt = 1e-4;
    int k, i;
    make(&pl, 3, 0);
    for (k = 0; k < 50; ++k) {
        ck_assert_int_eq(marv_sim_plant_step(&pl, 0.3, 0.6, 0.1), 0);
    }
    marv_sim_plant_get_output(&pl, &o1);
    ck_assert_int_eq(marv_sim_plant_step(&pl, 0.3, 0.6, dt), 0);
    marv_sim_plant_get_output(&pl, &o2);
    for (i = 0; i <= 3; ++i) {
        double vx = (o2.x[i] - o1.x[i]) / dt, vy = (o2.y[i] - o1.y[i]) / dt;
        double psi = 0.5 * (o1.psi[i] + o2.psi[i]);
        ck_assert_double_eq_tol(-vx * sin(psi) + vy * cos(psi), 0.0, 1e-6);
        ck_assert_double_eq_tol(vx * cos(psi) + vy * sin(psi), 0.5 * (o1.u[i] + o2.u[i]), 1e-6);
        ck_assert_double_eq_tol((o2.psi[i] - o1.psi[i]) / dt, 0.5 * (o1.w[i] + o2.w[i]), 1e-6);
    }
}
END_TEST

static Suite *suite(void)
{
    Suite *s = suite_create("sim_plant");
    TCase *tc = tcase_create("plant");
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, test_defaults_are_paper_values);
    tcase_add_test(tc, test_validation_codes);
    tcase_add_loop_test(tc, test_straight_reversing_keeps_gamma_zero, 0, MARV_SIM_MAX_TRAILERS);
    tcase_add_test(tc, test_speed_decay_analytic);
    tcase_add_test(tc, test_turn_rate_decay);
    tcase_add_test(tc, test_steady_state_speed);
    tcase_add_test(tc, test_steady_state_coupled);
    tcase_add_test(tc, test_drive_saturation);
    tcase_add_test(tc, test_circle_steady_hitch_angles);
    tcase_add_test(tc, test_on_axle_steady_angle);
    tcase_add_loop_test(tc, test_rk4_1khz_vs_4khz, 0, 2);
    tcase_add_test(tc, test_step_subdivision);
    tcase_add_test(tc, test_control_point_round_trip);
    tcase_add_test(tc, test_control_point_right_angle);
    tcase_add_test(tc, test_jackknife_flag);
    tcase_add_test(tc, test_wheel_speeds_and_velocities);
    tcase_add_test(tc, test_trailer_no_side_slip);
    suite_add_tcase(s, tc);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(suite());
    int failed;
    srunner_run_all(sr, CK_NORMAL);
    failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}
