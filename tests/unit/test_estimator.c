/* Unit tests of marv_estimator: odometry (straight line, pure rotation, constant-curvature arc
 * against the analytic circle), counter wrap-around (32 and 16 bits), hitch angles, heading
 * rates, ideal mode and every rejected input. Expectations are computed here in double from
 * the geometry of a differential drive. */
#include <check.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "marv/marv_estimator.h"

#define R_W 0.0975
#define B_W 0.33
#define TPR 76600.0
#define M_PER_TICK (2.0 * M_PI * R_W / TPR)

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

static marv_estimator_params defaults(void)
{
    marv_estimator_params p;
    marv_estimator_default_params(&p);
    return p;
}

static const uint32_t ZERO_COUNTS[MARV_MAX_TRAILERS] = {0u, 0u, 0u, 0u};

START_TEST(test_defaults)
{
    const marv_estimator_params p = defaults();
    ck_assert_double_eq_tol(p.wheel_radius_m, 0.0975, 1e-7);
    ck_assert_double_eq_tol(p.track_width_m, 0.33, 1e-7);
    ck_assert_uint_eq(p.ticks_per_rev, 500u * 4u * 383u / 10u); /* 76600 */
    ck_assert_uint_eq(p.counter_bits, 32u);
    ck_assert_uint_eq(p.n_hitches, 2u);
    ck_assert_uint_eq(p.hitch_resolution, 4096u);
    ck_assert_int_eq(p.hitch_sign[0], 1);
    ck_assert_int_eq(marv_estimator_check_params(&p), MARV_OK);
}
END_TEST

/* Drive `steps` updates of (dl, dr) ticks every `period_ms`, starting from raw counters
 * (l0, r0). */
static void drive(marv_estimator *e, uint32_t *now, uint32_t *l, uint32_t *r, int32_t dl,
                  int32_t dr, int steps, uint32_t period_ms)
{
    int k;
    for (k = 0; k < steps; ++k) {
        *now += period_ms;
        *l += (uint32_t)dl; /* modulo 2^32, like a hardware counter */
        *r += (uint32_t)dr;
        ck_assert_int_eq(marv_estimator_update(e, *now, *l, *r, ZERO_COUNTS), MARV_OK);
    }
}

START_TEST(test_straight_line)
{
    marv_estimator e;
    const marv_estimator_params p = defaults();
    const marv_est_state *s;
    uint32_t now = 5000u, l = 123u, r = 456u;
    const double psi0 = 0.3;
    double dist;
    ck_assert_int_eq(marv_estimator_init(&e, &p, now, MARV_R(1.0), MARV_R(2.0), MARV_R(0.3), l, r,
                                         NULL),
                     MARV_OK);
    drive(&e, &now, &l, &r, 1000, 1000, 50, 100u);
    s = marv_estimator_state(&e);
    ck_assert_ptr_nonnull(s);
    dist = 50.0 * 1000.0 * M_PER_TICK;
    ck_assert_double_eq_tol(s->x, 1.0 + dist * cos(psi0), 1e-5);
    ck_assert_double_eq_tol(s->y, 2.0 + dist * sin(psi0), 1e-5);
    ck_assert_double_eq_tol(s->psi[0], psi0, 1e-6);
    ck_assert_double_eq_tol(s->u0, 1000.0 * M_PER_TICK / 0.1, 1e-5);
    ck_assert_double_eq_tol(s->omega0, 0.0, 1e-7);
    ck_assert_uint_eq(s->updates, 50u);
    ck_assert_uint_eq(s->stamp_ms, now);
    /* backwards along the same line returns to the start, u0 < 0 */
    drive(&e, &now, &l, &r, -2000, -2000, 25, 100u);
    ck_assert_double_eq_tol(s->x, 1.0, 1e-5);
    ck_assert_double_eq_tol(s->y, 2.0, 1e-5);
    ck_assert_double_eq_tol(s->u0, -2000.0 * M_PER_TICK / 0.1, 1e-5);
    /* aligned chain: trailers follow the tractor heading, no rates */
    ck_assert_double_eq_tol(s->psi[1], psi0, 1e-6);
    ck_assert_double_eq_tol(s->psi[2], psi0, 1e-6);
    ck_assert_double_eq_tol(s->psi_dot[1], 0.0, 1e-6);
}
END_TEST

START_TEST(test_pure_rotation)
{
    marv_estimator e;
    const marv_estimator_params p = defaults();
    const marv_est_state *s;
    uint32_t now = 0u, l = 0u, r = 0u;
    const double dpsi = 2.0 * 500.0 * M_PER_TICK / B_W; /* per update */
    int steps = 40;
    ck_assert_int_eq(marv_estimator_init(&e, &p, now, MARV_R(-1.0), MARV_R(0.5), MARV_R(3.0), l, r,
                                         ZERO_COUNTS),
                     MARV_OK);
    drive(&e, &now, &l, &r, -500, 500, steps, 50u);
    s = marv_estimator_state(&e);
    ck_assert_double_eq_tol(s->x, -1.0, 1e-6);
    ck_assert_double_eq_tol(s->y, 0.5, 1e-6);
    ck_assert_double_eq_tol(wrap(s->psi[0] - (3.0 + steps * dpsi)), 0.0, 1e-5);
    ck_assert(s->psi[0] > -M_PI && s->psi[0] <= M_PI); /* wrapped */
    ck_assert_double_eq_tol(s->u0, 0.0, 1e-7);
    ck_assert_double_eq_tol(s->omega0, dpsi / 0.05, 1e-5);
    ck_assert_double_eq_tol(s->psi_dot[0], dpsi / 0.05, 1e-5);
    /* rigid aligned chain rotating in place: every element has the same rate */
    ck_assert_double_eq_tol(s->psi_dot[1], dpsi / 0.05, 1e-4);
    ck_assert_double_eq_tol(s->psi_dot[2], dpsi / 0.05, 1e-4);
}
END_TEST

/* Constant wheel increments: the midpoint runs on a circle of radius
 * R = (b/2)(dr + dl)/(dr - dl) around c = p0 + R (-sin psi0, cos psi0). */
static void check_arc(const marv_estimator_params *p, uint32_t l0, uint32_t r0, int32_t dl,
                      int32_t dr, int steps)
{
    marv_estimator e;
    const marv_est_state *s;
    uint32_t now = 1000u, l = l0, r = r0;
    const double x0 = 0.5, y0 = -0.25, psi0 = -2.0;
    const double sl = dl * M_PER_TICK, sr = dr * M_PER_TICK;
    const double rad = 0.5 * B_W * (sr + sl) / (sr - sl);
    const double cx = x0 - rad * sin(psi0), cy = y0 + rad * cos(psi0);
    const double psi = psi0 + steps * (sr - sl) / B_W;
    ck_assert_int_eq(marv_estimator_init(&e, p, now, (marv_real)x0, (marv_real)y0,
                                         (marv_real)psi0, l, r, NULL),
                     MARV_OK);
    drive(&e, &now, &l, &r, dl, dr, steps, 100u);
    s = marv_estimator_state(&e);
    ck_assert_double_eq_tol(s->x, cx + rad * sin(psi), 2e-5);
    ck_assert_double_eq_tol(s->y, cy - rad * cos(psi), 2e-5);
    ck_assert_double_eq_tol(wrap(s->psi[0] - psi), 0.0, 2e-5);
    ck_assert_double_eq_tol(s->u0, 0.5 * (sr + sl) / 0.1, 1e-5);
    ck_assert_double_eq_tol(s->omega0, (sr - sl) / B_W / 0.1, 1e-5);
}

START_TEST(test_arc)
{
    const marv_estimator_params p = defaults();
    /* radius 0.33 m, almost three turns */
    check_arc(&p, 0u, 0u, 3000, 9000, 120);
    /* backwards (u0 < 0), radius -0.275 m */
    check_arc(&p, 77u, 99u, -8000, -2000, 60);
}
END_TEST

START_TEST(test_wrap_32)
{
    const marv_estimator_params p = defaults();
    /* forward across 2^32 -> 0 on both wheels */
    check_arc(&p, 0xFFFFF000u, 0xFFFF0000u, 3000, 9000, 120);
    /* backward across 0 -> 2^32 - 1 */
    check_arc(&p, 0x00000800u, 0x00010000u, -8000, -2000, 60);
}
END_TEST

START_TEST(test_wrap_16)
{
    marv_estimator_params p = defaults();
    marv_estimator e;
    const marv_est_state *s;
    uint32_t now = 0u;
    uint32_t l = 0xFF00u, r = 0x0100u;
    int k;
    const int steps = 50; /* 50 x 15000 ticks = 11+ wraps of a 16-bit counter */
    double dist;
    p.counter_bits = 16u;
    p.max_tick_step = 20000u;
    ck_assert_int_eq(marv_estimator_check_params(&p), MARV_OK);
    check_arc(&p, 0xFF00u, 0x0100u, 3000, 9000, 120);
    check_arc(&p, 0x0010u, 0xFFF0u, -8000, -2000, 60);
    /* straight line with wrapping 16-bit counters passed sign-extended (high bits ignored) */
    ck_assert_int_eq(marv_estimator_init(&e, &p, now, MARV_R(0.0), MARV_R(0.0), MARV_R(0.0), l, r,
                                         NULL),
                     MARV_OK);
    for (k = 0; k < steps; ++k) {
        uint32_t lr, rr;
        now += 100u;
        l = (l + 15000u) & 0xFFFFu;
        r = (r + 15000u) & 0xFFFFu;
        lr = (l & 0x8000u) ? (l | 0xFFFF0000u) : l;
        rr = r;
        ck_assert_int_eq(marv_estimator_update(&e, now, lr, rr, ZERO_COUNTS), MARV_OK);
    }
    s = marv_estimator_state(&e);
    dist = steps * 15000.0 * M_PER_TICK;
    ck_assert_double_eq_tol(s->x, dist, 1e-4);
    ck_assert_double_eq_tol(s->y, 0.0, 1e-6);
    ck_assert_double_eq_tol(s->psi[0], 0.0, 1e-6);
}
END_TEST

START_TEST(test_tick_jump)
{
    marv_estimator e;
    marv_estimator copy;
    const marv_estimator_params p = defaults();
    uint32_t now = 0u, l = 0u, r = 0u;
    ck_assert_int_eq(marv_estimator_init(&e, &p, now, MARV_R(0.0), MARV_R(0.0), MARV_R(0.0), l, r,
                                         NULL),
                     MARV_OK);
    drive(&e, &now, &l, &r, 1000, 1000, 3, 100u);
    memcpy(&copy, &e, sizeof(e));
    ck_assert_int_eq(marv_estimator_update(&e, now + 100u, l + 25001u, r, ZERO_COUNTS),
                     MARV_EST_E_TICK_JUMP);
    ck_assert_int_eq(marv_estimator_update(&e, now + 100u, l, r - 25001u, ZERO_COUNTS),
                     MARV_EST_E_TICK_JUMP);
    ck_assert_int_eq(memcmp(&copy, &e, sizeof(e)), 0); /* nothing updated */
    /* exactly at the limit is accepted */
    ck_assert_int_eq(marv_estimator_update(&e, now + 100u, l + 25000u, r + 25000u, ZERO_COUNTS),
                     MARV_OK);
    now += 100u;
    l += 25000u;
    r += 25000u;
    /* a counter reset: rejected, then accepted with resync, no motion */
    ck_assert_int_eq(marv_estimator_update(&e, now + 100u, 0x70000000u, r, ZERO_COUNTS),
                     MARV_EST_E_TICK_JUMP);
    ck_assert_int_eq(marv_estimator_resync_ticks(&e, 0x70000000u, r), MARV_OK);
    {
        const double x_before = marv_estimator_state(&e)->x;
        ck_assert_int_eq(marv_estimator_update(&e, now + 100u, 0x70000000u, r, ZERO_COUNTS),
                         MARV_OK);
        ck_assert_double_eq_tol(marv_estimator_state(&e)->x, x_before, 1e-9);
        ck_assert_double_eq_tol(marv_estimator_state(&e)->u0, 0.0, 1e-9);
    }
}
END_TEST

START_TEST(test_hitch_angles)
{
    marv_estimator_params p = defaults();
    marv_estimator e;
    marv_real g;
    const double c = 2.0 * M_PI / 4096.0;
    uint32_t counts[2];
    const marv_est_state *s;
    p.hitch_zero[0] = 1000u;
    p.hitch_zero[1] = 100u;
    p.hitch_sign[1] = -1;
    counts[0] = 2024u; /* +1024 counts = +90 deg */
    counts[1] = 4000u; /* -(4000 - 100) = -3900 counts = +196 counts after the wrap */
    ck_assert_int_eq(marv_estimator_init(&e, &p, 0u, MARV_R(0.0), MARV_R(0.0), MARV_R(0.5), 0u, 0u,
                                         counts),
                     MARV_OK);
    s = marv_estimator_state(&e);
    ck_assert_double_eq_tol(s->gamma[1], M_PI / 2.0, 1e-6);
    ck_assert_double_eq_tol(s->gamma[2], 196.0 * c, 1e-6);
    ck_assert_double_eq_tol(s->gamma[0], 0.0, 1e-9);
    /* psi_i = psi_{i-1} - gamma_i */
    ck_assert_double_eq_tol(s->psi[1], 0.5 - M_PI / 2.0, 1e-6);
    ck_assert_double_eq_tol(s->psi[2], 0.5 - M_PI / 2.0 - 196.0 * c, 1e-6);
    /* single counts */
    ck_assert_int_eq(marv_estimator_hitch_angle(&e, 0u, 0u, &g), MARV_OK);
    ck_assert_double_eq_tol(g, -1000.0 * c, 1e-6);
    ck_assert_int_eq(marv_estimator_hitch_angle(&e, 0u, 1000u, &g), MARV_OK);
    ck_assert_double_eq_tol(g, 0.0, 1e-9);
    ck_assert_int_eq(marv_estimator_hitch_angle(&e, 0u, 3048u, &g), MARV_OK); /* +2048: pi */
    ck_assert_double_eq_tol(g, M_PI, 1e-6);
    ck_assert_int_eq(marv_estimator_hitch_angle(&e, 0u, 3049u, &g), MARV_OK); /* wraps to -pi+ */
    ck_assert_double_eq_tol(g, -M_PI + c, 1e-6);
    ck_assert_int_eq(marv_estimator_hitch_angle(&e, 0u, 4095u, &g), MARV_OK);
    ck_assert_double_eq_tol(g, (3095.0 - 4096.0) * c, 1e-6);
    ck_assert_int_eq(marv_estimator_hitch_angle(&e, 1u, 110u, &g), MARV_OK); /* sign -1 */
    ck_assert_double_eq_tol(g, -10.0 * c, 1e-6);
    ck_assert_int_eq(marv_estimator_hitch_angle(&e, 0u, 4096u, &g), MARV_E_RANGE);
    ck_assert_int_eq(marv_estimator_hitch_angle(&e, 2u, 0u, &g), MARV_E_RANGE);
    ck_assert_int_eq(marv_estimator_hitch_angle(NULL, 0u, 0u, &g), MARV_E_NULL);
    /* a count out of range in an update is rejected, nothing changes */
    counts[1] = 4096u;
    ck_assert_int_eq(marv_estimator_update(&e, 100u, 10u, 10u, counts), MARV_E_RANGE);
    ck_assert_uint_eq(s->updates, 0u);
    ck_assert_double_eq_tol(s->x, 0.0, 1e-9);
    counts[1] = 4000u;
    counts[0] = 4096u;
    ck_assert_int_eq(marv_estimator_init(&e, &p, 0u, MARV_R(0.0), MARV_R(0.0), MARV_R(0.5), 0u, 0u,
                                         counts),
                     MARV_E_RANGE);
}
END_TEST

/* Tractor turning in place at w, hitch 1 opening by +10 counts per 100 ms, hitch 2 fixed:
 * psi1_dot = w - gamma1_dot and psi2_dot = psi1_dot. */
START_TEST(test_heading_rates)
{
    marv_estimator e;
    const marv_estimator_params p = defaults();
    const marv_est_state *s;
    const double c = 2.0 * M_PI / 4096.0;
    const double w = 2.0 * 300.0 * M_PER_TICK / B_W / 0.1;
    uint32_t counts[2] = {4000u, 50u};
    uint32_t now = 0xFFFFFF00u; /* the millisecond clock wraps during the test */
    uint32_t l = 0u, r = 0u;
    int k;
    ck_assert_int_eq(marv_estimator_init(&e, &p, now, MARV_R(0.0), MARV_R(0.0), MARV_R(0.0), l, r,
                                         counts),
                     MARV_OK);
    s = marv_estimator_state(&e);
    for (k = 0; k < 30; ++k) {
        now += 100u;
        l -= 300u;
        r += 300u;
        counts[0] = (counts[0] + 10u) % 4096u; /* wraps 4095 -> 0 */
        ck_assert_int_eq(marv_estimator_update(&e, now, l, r, counts), MARV_OK);
        ck_assert_double_eq_tol(s->psi_dot[0], w, 1e-4);
        ck_assert_double_eq_tol(s->psi_dot[1], w - 10.0 * c / 0.1, 1e-3);
        ck_assert_double_eq_tol(s->psi_dot[2], w - 10.0 * c / 0.1, 1e-3);
        ck_assert_double_eq_tol(wrap(s->psi[0] - s->psi[1] - s->gamma[1]), 0.0, 1e-5);
    }
}
END_TEST

/* Two updates in the same millisecond: the velocities are kept, the motion carried over. */
START_TEST(test_zero_dt)
{
    marv_estimator e;
    const marv_estimator_params p = defaults();
    const marv_est_state *s;
    ck_assert_int_eq(marv_estimator_init(&e, &p, 0u, MARV_R(0.0), MARV_R(0.0), MARV_R(0.0), 0u, 0u,
                                         NULL),
                     MARV_OK);
    s = marv_estimator_state(&e);
    ck_assert_int_eq(marv_estimator_update(&e, 100u, 1000u, 1000u, ZERO_COUNTS), MARV_OK);
    ck_assert_double_eq_tol(s->u0, 1000.0 * M_PER_TICK / 0.1, 1e-6);
    ck_assert_int_eq(marv_estimator_update(&e, 100u, 3000u, 3000u, ZERO_COUNTS), MARV_OK);
    ck_assert_double_eq_tol(s->u0, 1000.0 * M_PER_TICK / 0.1, 1e-6); /* kept */
    ck_assert_double_eq_tol(s->x, 3000.0 * M_PER_TICK, 1e-6);      /* pose integrated */
    ck_assert_int_eq(marv_estimator_update(&e, 200u, 4000u, 4000u, ZERO_COUNTS), MARV_OK);
    ck_assert_double_eq_tol(s->u0, 3000.0 * M_PER_TICK / 0.1, 1e-6); /* 2000 + 1000 ticks */
    /* time going backwards is rejected */
    ck_assert_int_eq(marv_estimator_update(&e, 150u, 4000u, 4000u, ZERO_COUNTS), MARV_EST_E_TIME);
    ck_assert_uint_eq(s->stamp_ms, 200u);
}
END_TEST

/* Ideal mode: exact poses on a circle, backwards (u < 0) with a constant hitch drift. */
START_TEST(test_ideal)
{
    marv_estimator e;
    const marv_estimator_params p = defaults();
    const marv_est_state *s;
    const double u = -0.35, w = 1.5, rate_g = 0.05;
    const double rad = u / w;
    marv_real g[2];
    uint32_t now = 0u;
    int k;
    g[0] = MARV_R(0.1);
    g[1] = MARV_R(-0.2);
    ck_assert_int_eq(marv_estimator_init_ideal(&e, &p, now, MARV_R(0.0), MARV_R(0.0), MARV_R(0.0),
                                               g),
                     MARV_OK);
    s = marv_estimator_state(&e);
    ck_assert_double_eq_tol(s->psi[1], -0.1, 1e-6);
    ck_assert_double_eq_tol(s->psi[2], 0.1, 1e-6);
    for (k = 1; k <= 100; ++k) {
        const double t = 0.1 * k;
        const double psi = w * t;
        now += 100u;
        g[0] = (marv_real)(0.1 + rate_g * t);
        ck_assert_int_eq(marv_estimator_set_ideal(&e, now, (marv_real)(rad * sin(psi)),
                                                  (marv_real)(rad * (1.0 - cos(psi))),
                                                  (marv_real)psi, g),
                         MARV_OK);
        ck_assert_double_eq_tol(s->u0, u, 5e-5);
        ck_assert_double_eq_tol(s->omega0, w, 1e-4);
        ck_assert_double_eq_tol(s->psi_dot[1], w - rate_g, 1e-4);
        ck_assert_double_eq_tol(s->psi_dot[2], w - rate_g, 1e-4);
        ck_assert_double_eq_tol(wrap(s->psi[0] - psi), 0.0, 1e-5);
    }
    g[1] = (marv_real)NAN;
    ck_assert_int_eq(marv_estimator_set_ideal(&e, now + 100u, MARV_R(0.0), MARV_R(0.0),
                                              MARV_R(0.0), g),
                     MARV_E_NONFINITE);
    g[1] = MARV_R(0.0);
    ck_assert_int_eq(marv_estimator_set_ideal(&e, now + 100u, (marv_real)INFINITY, MARV_R(0.0),
                                              MARV_R(0.0), g),
                     MARV_E_NONFINITE);
    ck_assert_int_eq(marv_estimator_set_ideal(&e, now - 1u, MARV_R(0.0), MARV_R(0.0), MARV_R(0.0),
                                              g),
                     MARV_EST_E_TIME);
    ck_assert_int_eq(marv_estimator_set_ideal(&e, now, MARV_R(0.0), MARV_R(0.0), MARV_R(0.0), NULL),
                     MARV_E_NULL);
}
END_TEST

static int init_with(const marv_estimator_params *p)
{
    marv_estimator e;
    return marv_estimator_init(&e, p, 0u, MARV_R(0.0), MARV_R(0.0), MARV_R(0.0), 0u, 0u, NULL);
}

START_TEST(test_invalid_params)
{
    marv_estimator_params p;
    marv_estimator e;
    const marv_real nan = (marv_real)NAN;
    uint32_t counts[2] = {0u, 0u};

    p = defaults(); p.wheel_radius_m = MARV_R(0.0);
    ck_assert_int_eq(init_with(&p), MARV_EST_E_WHEEL_RADIUS);
    p.wheel_radius_m = nan;
    ck_assert_int_eq(init_with(&p), MARV_EST_E_WHEEL_RADIUS);
    p = defaults(); p.track_width_m = MARV_R(-0.3);
    ck_assert_int_eq(init_with(&p), MARV_EST_E_TRACK_WIDTH);
    p.track_width_m = (marv_real)INFINITY;
    ck_assert_int_eq(init_with(&p), MARV_EST_E_TRACK_WIDTH);
    p = defaults(); p.ticks_per_rev = 0u;
    ck_assert_int_eq(init_with(&p), MARV_EST_E_TICKS_PER_REV);
    p = defaults(); p.counter_bits = 7u;
    ck_assert_int_eq(init_with(&p), MARV_EST_E_COUNTER_BITS);
    p.counter_bits = 33u;
    ck_assert_int_eq(init_with(&p), MARV_EST_E_COUNTER_BITS);
    p = defaults(); p.max_tick_step = 0u;
    ck_assert_int_eq(init_with(&p), MARV_EST_E_MAX_TICK_STEP);
    p = defaults(); p.counter_bits = 16u; /* default 25000 is fine for 16 bits ... */
    ck_assert_int_eq(init_with(&p), MARV_OK);
    p.max_tick_step = 32768u; /* ... 2^15 is not */
    ck_assert_int_eq(init_with(&p), MARV_EST_E_MAX_TICK_STEP);
    p = defaults(); p.n_hitches = 0u;
    ck_assert_int_eq(init_with(&p), MARV_EST_E_N_HITCHES);
    p.n_hitches = MARV_MAX_TRAILERS + 1u;
    ck_assert_int_eq(init_with(&p), MARV_EST_E_N_HITCHES);
    p.n_hitches = MARV_MAX_TRAILERS;
    ck_assert_int_eq(init_with(&p), MARV_OK);
    p = defaults(); p.hitch_resolution = 1u;
    ck_assert_int_eq(init_with(&p), MARV_EST_E_HITCH_RES);
    p.hitch_resolution = (1u << 24) + 1u;
    ck_assert_int_eq(init_with(&p), MARV_EST_E_HITCH_RES);
    p = defaults(); p.hitch_zero[1] = 4096u;
    ck_assert_int_eq(init_with(&p), MARV_EST_E_HITCH_ZERO);
    p.n_hitches = 1u; /* only the used hitches are checked */
    ck_assert_int_eq(init_with(&p), MARV_OK);
    p = defaults(); p.hitch_sign[0] = 0;
    ck_assert_int_eq(init_with(&p), MARV_EST_E_HITCH_SIGN);
    p.hitch_sign[0] = 2;
    ck_assert_int_eq(init_with(&p), MARV_EST_E_HITCH_SIGN);
    ck_assert_int_eq(marv_estimator_check_params(NULL), MARV_E_NULL);

    /* init inputs */
    p = defaults();
    ck_assert_int_eq(marv_estimator_init(NULL, &p, 0u, MARV_R(0.0), MARV_R(0.0), MARV_R(0.0), 0u,
                                         0u, NULL),
                     MARV_E_NULL);
    ck_assert_int_eq(marv_estimator_init(&e, NULL, 0u, MARV_R(0.0), MARV_R(0.0), MARV_R(0.0), 0u,
                                         0u, NULL),
                     MARV_E_NULL);
    ck_assert_int_eq(marv_estimator_init(&e, &p, 0u, nan, MARV_R(0.0), MARV_R(0.0), 0u, 0u, NULL),
                     MARV_E_NONFINITE);
    ck_assert_int_eq(marv_estimator_init(&e, &p, 0u, MARV_R(0.0), MARV_R(0.0), nan, 0u, 0u, NULL),
                     MARV_E_NONFINITE);
    /* a failed init leaves the estimator unusable */
    ck_assert_ptr_null(marv_estimator_state(&e));
    ck_assert_int_eq(marv_estimator_update(&e, 10u, 0u, 0u, counts), MARV_EST_E_NOT_INIT);
    ck_assert_int_eq(marv_estimator_set_ideal(&e, 10u, MARV_R(0.0), MARV_R(0.0), MARV_R(0.0),
                                              (const marv_real *)NULL),
                     MARV_E_NULL);
    {
        marv_real g[2] = {MARV_R(0.0), MARV_R(0.0)};
        marv_real gr;
        ck_assert_int_eq(marv_estimator_set_ideal(&e, 10u, MARV_R(0.0), MARV_R(0.0), MARV_R(0.0),
                                                  g),
                         MARV_EST_E_NOT_INIT);
        ck_assert_int_eq(marv_estimator_resync_ticks(&e, 0u, 0u), MARV_EST_E_NOT_INIT);
        ck_assert_int_eq(marv_estimator_hitch_angle(&e, 0u, 0u, &gr), MARV_EST_E_NOT_INIT);
        g[0] = nan;
        ck_assert_int_eq(marv_estimator_init_ideal(&e, &p, 0u, MARV_R(0.0), MARV_R(0.0),
                                                   MARV_R(0.0), g),
                         MARV_E_NONFINITE);
        p.wheel_radius_m = MARV_R(-1.0);
        ck_assert_int_eq(marv_estimator_init_ideal(&e, &p, 0u, MARV_R(0.0), MARV_R(0.0),
                                                   MARV_R(0.0), NULL),
                         MARV_EST_E_WHEEL_RADIUS);
        p = defaults();
    }
    ck_assert_int_eq(marv_estimator_init(&e, &p, 0u, MARV_R(0.0), MARV_R(0.0), MARV_R(0.0), 0u, 0u,
                                         NULL),
                     MARV_OK);
    ck_assert_int_eq(marv_estimator_update(&e, 10u, 0u, 0u, NULL), MARV_E_NULL);
    ck_assert_int_eq(marv_estimator_update(NULL, 10u, 0u, 0u, counts), MARV_E_NULL);
    ck_assert_int_eq(marv_estimator_resync_ticks(NULL, 0u, 0u), MARV_E_NULL);
    ck_assert_ptr_null(marv_estimator_state(NULL));
}
END_TEST

static Suite *estimator_suite(void)
{
    Suite *s = suite_create("marv_estimator");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, test_defaults);
    tcase_add_test(tc, test_straight_line);
    tcase_add_test(tc, test_pure_rotation);
    tcase_add_test(tc, test_arc);
    tcase_add_test(tc, test_wrap_32);
    tcase_add_test(tc, test_wrap_16);
    tcase_add_test(tc, test_tick_jump);
    tcase_add_test(tc, test_hitch_angles);
    tcase_add_test(tc, test_heading_rates);
    tcase_add_test(tc, test_zero_dt);
    tcase_add_test(tc, test_ideal);
    tcase_add_test(tc, test_invalid_params);
    suite_add_tcase(s, tc);
    return s;
}

int main(void)
{
    int failed;
    SRunner *sr = srunner_create(estimator_suite());
    srunner_run_all(sr, CK_NORMAL);
    failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return (failed == 0) ? EXIT_SUCCESS : EXIT_FAILURE;
}
