/* Unit tests of marv_best (the method `best`): the steady-turn curvature cap against the
 * geometry worked out by hand, the path-following law's signs and steady state on a straight
 * line and a circle (closed form), the margin and its prediction against the hitch dynamics
 * integrated here independently, the drive's limits, the forward recovery's entry, steering
 * and exit, and the parameter checks. */
#include <check.h>
#include <math.h>
#include <string.h>

#include "marv/marv_best.h"
#include "marv/marv_chain.h"

#define DEG (M_PI / 180.0)

static marv_chain_params chain2(void)
{
    marv_chain_params c;
    ck_assert_int_eq(marv_chain_default_params(&c), MARV_OK); /* L0 0.30, L 0.455, Lh1 0.28 */
    return c;
}

static marv_best g_b;
static marv_real g_gamma[MARV_MAX_TRAILERS + 1];

/* A chain reversing along +x (the path's tangent +x, speed -0.35 moves the point towards -x:
 * travel direction -x, so the reversing chain faces +x: psi = 0). */
static marv_best_input straight_input(const marv_chain_params *c)
{
    marv_best_input in;
    memset(&in, 0, sizeof(in));
    memset(g_gamma, 0, sizeof(g_gamma));
    in.chain = c;
    in.gamma = g_gamma;
    in.psi0 = in.psiN = 0.0f;
    in.tx = 1.0f;
    in.ty = 0.0f;
    in.kappa = 0.0f;
    in.cross_track = 0.0f;
    in.speed = -0.35f;
    in.u_max = 0.75f;
    in.w_max = (float)(100.0 * DEG);
    in.jackknife_limit = (float)(90.0 * DEG);
    in.dt = 0.1f;
    return in;
}

static void init_default(void)
{
    marv_best_params p;
    ck_assert_int_eq(marv_best_default_params(&p), MARV_OK);
    ck_assert_int_eq(marv_best_init(&g_b, &p), MARV_OK);
}

/* Steps until the soft start has brought the speed up (the scale rises 0.05 a step). */
static marv_best_output settle(marv_best_input *in, int steps)
{
    marv_best_output o;
    int k;
    memset(&o, 0, sizeof(o));
    for (k = 0; k < steps; ++k) {
        ck_assert_int_eq(marv_best_step(&g_b, in, &o), MARV_OK);
    }
    return o;
}

/* ---------------------------------------------------------------- the curvature cap */
/* The paper's chain in a steady reversing turn of the last axle on radius R: the last hitch is
 * gamma_2 = atan(L2 / R) + atan(Lh1 / R1), R1 = sqrt(R^2 + L2^2 - Lh1^2), and the first
 * gamma_1 = atan(L1 / R1) + atan(L0 / R0), R0 = sqrt(R1^2 + L1^2 - L0^2). */
static double hand_gamma_max(double R)
{
    const double L = 0.455, Lh1 = 0.28, L0 = 0.30;
    const double R1 = sqrt(R * R + L * L - Lh1 * Lh1);
    const double R0 = sqrt(R1 * R1 + L * L - L0 * L0);
    const double g2 = atan(L / R) + atan(Lh1 / R1);
    const double g1 = atan(L / R1) + atan(L0 / R0);
    return g1 > g2 ? g1 : g2;
}

START_TEST(test_curvature_for_steady_turn)
{
    const marv_chain_params c = chain2();
    double k, R;
    /* at R = 1 m: gamma_2 = 24.46 + 14.78 = 39.24 deg (hand) */
    ck_assert_double_eq_tol(hand_gamma_max(1.0) / DEG, 39.24, 0.02);
    k = (double)marv_best_curvature_for(&c, (float)(60.0 * DEG));
    R = 1.0 / k;
    ck_assert_double_eq_tol(hand_gamma_max(R) / DEG, 60.0, 0.01);
    ck_assert_double_gt(k, 1.6);
    ck_assert_double_lt(k, 1.8);
    /* larger angles, larger curvatures */
    ck_assert_double_gt((double)marv_best_curvature_for(&c, (float)(70.0 * DEG)), k);
    ck_assert_double_eq((double)marv_best_curvature_for(NULL, 1.0f), 0.0);
    ck_assert_double_eq((double)marv_best_curvature_for(&c, -1.0f), 0.0);
}
END_TEST

/* ---------------------------------------------------------------- reversing along a line */
START_TEST(test_on_the_line_reverses_straight)
{
    const marv_chain_params c = chain2();
    marv_best_input in = straight_input(&c);
    marv_best_output o;
    init_default();
    o = settle(&in, 30);
    ck_assert_int_eq(o.mode, MARV_BEST_REVERSE);
    /* straight chain on the line: the last trailer backs at the full speed, no turn; the whole
     * chain, tractor included, moves at -0.35 m/s */
    ck_assert_double_eq_tol((double)o.uN, -0.35, 1e-6);
    ck_assert_double_eq_tol((double)o.wN, 0.0, 1e-6);
    ck_assert_double_eq_tol((double)o.u0, -0.35, 1e-5);
    ck_assert_double_eq_tol((double)o.w0, 0.0, 1e-5);
    ck_assert_double_eq_tol((double)o.speed_scale, 1.0, 1e-6);
    /* a straight chain is 90 deg from the limit */
    ck_assert_double_eq_tol((double)o.margin, 90.0 * DEG, 1e-4);
}
END_TEST

START_TEST(test_turns_towards_the_path)
{
    const marv_chain_params c = chain2();
    marv_best_input in = straight_input(&c);
    marv_best_output o;
    init_default();
    /* the control point 0.5 m left of +T: the travel direction is -x, so it is 0.5 m to the
     * RIGHT of the travel; the chain must move left of its motion, i.e. its motion heading
     * (theta = pi) must turn counter-clockwise: positive curvature along the motion, w_N > 0 */
    in.cross_track = 0.5f;
    o = settle(&in, 30);
    ck_assert_double_gt((double)o.kappa, 0.0);
    ck_assert_double_gt((double)o.wN, 0.0);
    ck_assert_double_lt((double)o.uN, 0.0);
    /* mirrored: the other way */
    init_default();
    in.cross_track = -0.5f;
    o = settle(&in, 30);
    ck_assert_double_lt((double)o.kappa, 0.0);
    /* a heading error alone: facing psi = +20 deg moves the motion heading to 200 deg, the
     * travel is 180 deg: turn clockwise (negative) */
    init_default();
    in.cross_track = 0.0f;
    in.psiN = in.psi0 = (float)(20.0 * DEG);
    o = settle(&in, 30);
    ck_assert_double_lt((double)o.kappa, 0.0);
    ck_assert_double_eq_tol((double)o.heading_error, -20.0 * DEG, 1e-5);
}
END_TEST

/* The paper's chain in its steady reversing turn with the point b ahead of the axle on a circle
 * of radius R (hand-derived): the axle runs on 1 / sqrt(R^2 - b^2), returned; the hitch angles
 * gamma_2, then gamma_1, as in hand_gamma_max. Travel direction -x at the point; the path turns
 * left along the travel: along +T it turns right, kappa(+T) = -1/R; the motion heading theta =
 * pi, the point's velocity is at theta + atan(b k) for curvature k along the motion, so the body
 * is rotated by -atan(b k_axle) from the tangent. */
static double steady_turn(marv_best_input *in, double R)
{
    const double b = 0.20;
    const double k_axle = 1.0 / sqrt(R * R - b * b);
    const double Ra = 1.0 / k_axle, L = 0.455, Lh1 = 0.28, L0 = 0.30;
    const double R1 = sqrt(Ra * Ra + L * L - Lh1 * Lh1), R0 = sqrt(R1 * R1 + L * L - L0 * L0);
    in->kappa = (float)(-1.0 / R);
    in->psiN = (float)(-atan(b * k_axle));
    g_gamma[2] = (float)(atan(L / Ra) + atan(Lh1 / R1));
    g_gamma[1] = (float)(atan(L / R1) + atan(L0 / R0));
    in->psi0 = in->psiN + g_gamma[1] + g_gamma[2];
    return k_axle;
}

/* On a circle of radius R with the point on it and the chain in its steady turn, the law
 * holds the axle's curvature 1 / sqrt(R^2 - b^2) (closed form; the point, b ahead of the axle
 * in the motion, runs on R) and needs no correction. */
START_TEST(test_circle_steady_state)
{
    marv_chain_params c = chain2();
    marv_best_input in = straight_input(&c);
    marv_best_output o;
    double k_axle;
    init_default();
    k_axle = steady_turn(&in, 3.0);
    o = settle(&in, 40);
    ck_assert_int_eq(o.mode, MARV_BEST_REVERSE);
    ck_assert_double_eq_tol((double)o.heading_error, 0.0, 1e-4);
    ck_assert_double_eq_tol((double)o.kappa, k_axle, 1e-3);
    ck_assert_double_eq_tol((double)(o.wN / -o.uN), k_axle, 1e-3);
}
END_TEST

/* ---------------------------------------------------------------- the margin */
/* The prediction against the hitch dynamics integrated here: gamma_i' = w_{i-1} - w_i with
 * the backward transmission, from gamma = (0, 50 deg) under the law's command. */
START_TEST(test_margin_is_the_predicted_hitch_angle)
{
    const marv_chain_params c = chain2();
    marv_best_input in = straight_input(&c);
    marv_best_output o;
    marv_best_params p;
    double g1 = 0.0, g2 = 50.0 * DEG, gmax;
    int k;
    init_default();
    ck_assert_int_eq(marv_best_default_params(&p), MARV_OK);
    g_gamma[1] = 0.0f;
    g_gamma[2] = (float)g2;
    in.psi0 = in.psiN + g_gamma[1] + g_gamma[2];
    ck_assert_int_eq(marv_best_step(&g_b, &in, &o), MARV_OK);
    /* integrate the chain for horizon_s under the first (unscaled) command: uN = -0.35 and
     * wN = 0.35 * kappa; the law's kappa there is o.kappa before the schedule, so redo the
     * integration for the commanded curvature bounds: the margin is at most 90 - 50 deg and
     * it reflects that gamma_2 relaxes (reversing is stable for the last hitch) while gamma_1
     * is pushed: both within the hitch limit */
    {
        const double uN = -0.35, L2 = 0.455, Lh1 = 0.28, L0 = 0.30, L1 = 0.455;
        const double wN = 0.35 * (double)o.kappa; /* the commanded curvature at -0.35 m/s */
        const double h = (double)p.horizon_s / 4.0;
        for (k = 0; k < 4; ++k) {
            const double u1 = uN * cos(g2) + wN * L2 * sin(g2);
            const double w1 = (uN * sin(g2) - wN * L2 * cos(g2)) / Lh1;
            const double w0 = (u1 * sin(g1) - w1 * L1 * cos(g1)) / L0;
            g1 += (w0 - w1) * h;
            g2 += (w1 - wN) * h;
        }
        gmax = fmax(50.0 * DEG, fmax(fabs(g1), fabs(g2)));
    }
    ck_assert_double_le((double)o.margin, 40.0 * DEG + 1e-4);
    ck_assert_double_eq_tol((double)o.margin, 90.0 * DEG - gmax, 2.0 * DEG);
}
END_TEST

/* A chain about to jackknife (gamma_2 at 85 deg): the margin is gone, the recovery starts,
 * and the tractor drives forward (u0 > 0) within its curvature limit. */
START_TEST(test_no_margin_starts_the_recovery)
{
    const marv_chain_params c = chain2();
    marv_best_input in = straight_input(&c);
    marv_best_output o;
    marv_best_params p;
    init_default();
    ck_assert_int_eq(marv_best_default_params(&p), MARV_OK);
    g_gamma[2] = (float)(85.0 * DEG);
    in.psi0 = in.psiN + g_gamma[2];
    ck_assert_int_eq(marv_best_step(&g_b, &in, &o), MARV_OK);
    ck_assert_double_lt((double)o.margin, (double)p.margin_stop);
    ck_assert_int_eq(o.mode, MARV_BEST_FORWARD);
    ck_assert_uint_eq(g_b.recoveries, 1u);
    ck_assert_double_eq_tol((double)o.u0, (double)p.fwd_speed, 1e-6);
    ck_assert_double_le(fabs((double)o.w0), (double)(p.kappa_fwd * p.fwd_speed) + 1e-6);
    ck_assert_double_eq((double)o.uN, 0.0);
}
END_TEST

/* Facing away from the path (the chain would reverse the wrong way, 170 deg off): forward at
 * once; the tractor turns towards the heading the chain needs (psi = 0 here: the chain must
 * face +x to back along -x; it faces 170 deg, so the tractor turns clockwise, w0 < 0... or
 * the short way: wrap(0 - 170) = -170 deg: clockwise). Once the chain faces within 45 deg of
 * that heading with the margin whole, and at least 1 s has passed, it reverses again. */
START_TEST(test_facing_away_recovers_forward_and_back)
{
    const marv_chain_params c = chain2();
    marv_best_input in = straight_input(&c);
    marv_best_output o;
    int k;
    init_default();
    in.psiN = in.psi0 = (float)(170.0 * DEG);
    ck_assert_int_eq(marv_best_step(&g_b, &in, &o), MARV_OK);
    ck_assert_int_eq(o.mode, MARV_BEST_FORWARD);
    ck_assert_double_gt((double)o.u0, 0.0);
    ck_assert_double_lt((double)o.w0, 0.0);
    /* the chain now faces 30 deg off, straight: still forward until 1 s has passed */
    in.psiN = in.psi0 = (float)(30.0 * DEG);
    for (k = 0; k < 8; ++k) {
        ck_assert_int_eq(marv_best_step(&g_b, &in, &o), MARV_OK);
        ck_assert_int_eq(o.mode, MARV_BEST_FORWARD);
    }
    for (k = 0; k < 3; ++k) {
        ck_assert_int_eq(marv_best_step(&g_b, &in, &o), MARV_OK);
    }
    ck_assert_int_eq(o.mode, MARV_BEST_REVERSE);
    /* reversing starts softly: the speed scale rises from 0 */
    ck_assert_double_le((double)o.speed_scale, 0.2);
    ck_assert_double_lt((double)o.uN, 0.0);
}
END_TEST

/* ---------------------------------------------------------------- the drive's limits */
START_TEST(test_drive_limits_scale_the_speed)
{
    const marv_chain_params c = chain2();
    marv_best_input in = straight_input(&c);
    marv_best_output o;
    init_default();
    in.u_max = 0.2f; /* slower than the requested 0.35 */
    o = settle(&in, 30);
    ck_assert_double_le(fabs((double)o.u0), 0.95 * 0.2 + 1e-6);
    ck_assert_double_eq_tol(fabs((double)o.u0), 0.95 * 0.2, 1e-4); /* as fast as allowed */
    ck_assert_double_eq_tol((double)o.speed_scale, 0.95 * 0.2 / 0.35, 1e-3);
}
END_TEST

/* Room for the dynamic compensator: in a turn the tractor moves faster than the last trailer;
 * its speed is held to 80 % of u_max when the requested speed is below that, and may use up to
 * 95 % when the requested speed itself needs it (straight chain: u0 = |speed|). */
START_TEST(test_drive_keeps_room_for_the_compensator)
{
    marv_chain_params c = chain2();
    marv_best_input in = straight_input(&c);
    marv_best_output o;
    const double k_axle = steady_turn(&in, 1.0);
    double U, umax;
    /* free: the drive far from binding */
    init_default();
    in.u_max = 10.0f;
    o = settle(&in, 40);
    U = fabs((double)o.u0);
    ck_assert_double_gt(U, 1.06 * 0.35); /* the tractor is faster in this turn */
    /* a drive limit with U between 80 % and 95 % of it: the speed is cut to 80 % */
    umax = U / 0.85;
    init_default();
    in.u_max = (float)umax;
    o = settle(&in, 40);
    ck_assert_double_eq_tol(fabs((double)o.u0), 0.8 * umax, 1e-3);
    ck_assert_double_eq_tol((double)o.kappa, k_axle, 1e-3); /* the curvature kept */
    /* straight, the requested 0.35 m/s above 80 % of u_max = 0.36: up to 95 % (0.342) */
    in = straight_input(&c);
    init_default();
    in.u_max = 0.36f;
    o = settle(&in, 40);
    ck_assert_double_eq_tol(fabs((double)o.u0), 0.95 * 0.36, 1e-4);
}
END_TEST

/* ---------------------------------------------------------------- checks */
START_TEST(test_params_and_inputs_checked)
{
    marv_best_params p;
    marv_chain_params c = chain2();
    marv_best_input in = straight_input(&c);
    marv_best_output o;
    ck_assert_int_eq(marv_best_default_params(NULL), MARV_E_NULL);
    ck_assert_int_eq(marv_best_default_params(&p), MARV_OK);
    ck_assert_int_eq(marv_best_validate(&p), MARV_OK);
    p.kappa_max = 0.0f;
    ck_assert_int_eq(marv_best_validate(&p), MARV_BEST_E_PARAM);
    marv_best_default_params(&p);
    p.margin_stop = p.margin_full;
    ck_assert_int_eq(marv_best_validate(&p), MARV_BEST_E_PARAM);
    marv_best_default_params(&p);
    p.fwd_done_heading = p.fwd_heading_on;
    ck_assert_int_eq(marv_best_validate(&p), MARV_BEST_E_PARAM);
    marv_best_default_params(&p);
    p.approach_max = (float)(100.0 * DEG);
    ck_assert_int_eq(marv_best_validate(&p), MARV_BEST_E_PARAM);
    marv_best_default_params(&p);
    p.k_theta = NAN;
    ck_assert_int_eq(marv_best_init(&g_b, &p), MARV_BEST_E_PARAM);
    init_default();
    in.psiN = NAN;
    ck_assert_int_eq(marv_best_step(&g_b, &in, &o), MARV_E_NONFINITE);
    ck_assert_int_eq(marv_best_step(&g_b, NULL, &o), MARV_E_NULL);
    in = straight_input(&c);
    in.dt = 0.0f;
    ck_assert_int_eq(marv_best_step(&g_b, &in, &o), MARV_E_NONFINITE);
}
END_TEST

/* The ablation's switches (marv_best_params.disabled): without the recovery a chain at 85 deg
 * keeps reversing at the schedule's floor speed; without the speed schedule too it reverses at
 * the full speed; an unknown bit is refused. */
START_TEST(test_parts_switch_off)
{
    const marv_chain_params c = chain2();
    marv_best_input in = straight_input(&c);
    marv_best_output o;
    marv_best_params p;
    g_gamma[2] = (float)(85.0 * DEG);
    in.psi0 = in.psiN + g_gamma[2];
    ck_assert_int_eq(marv_best_default_params(&p), MARV_OK);
    ck_assert_uint_eq(p.disabled, 0u);
    p.disabled = MARV_BEST_OFF_RECOVERY;
    ck_assert_int_eq(marv_best_init(&g_b, &p), MARV_OK);
    o = settle(&in, 30);
    ck_assert_int_eq(o.mode, MARV_BEST_REVERSE);
    ck_assert_uint_eq(g_b.recoveries, 0u);
    ck_assert_double_lt((double)o.margin, (double)p.margin_stop);
    ck_assert_double_eq_tol((double)o.speed_scale, (double)p.min_speed_frac, 1e-6);
    p.disabled = MARV_BEST_OFF_RECOVERY | MARV_BEST_OFF_SPEED;
    ck_assert_int_eq(marv_best_init(&g_b, &p), MARV_OK);
    o = settle(&in, 30);
    ck_assert_int_eq(o.mode, MARV_BEST_REVERSE);
    ck_assert_double_gt((double)o.speed_scale, 0.5); /* only the drive's limits slow it */
    p.disabled |= MARV_BEST_OFF_DRIVE;
    ck_assert_int_eq(marv_best_init(&g_b, &p), MARV_OK);
    o = settle(&in, 30);
    ck_assert_double_eq_tol((double)o.uN, -0.35, 1e-6);
    /* without the prediction the margin is the limit minus the angle now */
    p.disabled = MARV_BEST_OFF_RECOVERY | MARV_BEST_OFF_PREDICT | MARV_BEST_OFF_SHARE;
    ck_assert_int_eq(marv_best_init(&g_b, &p), MARV_OK);
    o = settle(&in, 1);
    ck_assert_double_eq_tol((double)o.margin, 5.0 * DEG, 1e-5);
    p.disabled = MARV_BEST_OFF_ALL + 1u;
    ck_assert_int_eq(marv_best_validate(&p), MARV_BEST_E_PARAM);
}
END_TEST

/* The same inputs give the same outputs (no hidden state beyond the struct). */
START_TEST(test_deterministic)
{
    const marv_chain_params c = chain2();
    marv_best_input in = straight_input(&c);
    marv_best_output a, b;
    marv_best copy;
    in.cross_track = 0.3f;
    in.psiN = in.psi0 = (float)(12.0 * DEG);
    init_default();
    (void)settle(&in, 5);
    copy = g_b;
    ck_assert_int_eq(marv_best_step(&g_b, &in, &a), MARV_OK);
    g_b = copy;
    ck_assert_int_eq(marv_best_step(&g_b, &in, &b), MARV_OK);
    ck_assert_int_eq(memcmp(&a, &b, sizeof(a)), 0);
}
END_TEST

static Suite *suite(void)
{
    Suite *s = suite_create("best");
    TCase *tc = tcase_create("best");
    tcase_add_test(tc, test_curvature_for_steady_turn);
    tcase_add_test(tc, test_on_the_line_reverses_straight);
    tcase_add_test(tc, test_turns_towards_the_path);
    tcase_add_test(tc, test_circle_steady_state);
    tcase_add_test(tc, test_margin_is_the_predicted_hitch_angle);
    tcase_add_test(tc, test_no_margin_starts_the_recovery);
    tcase_add_test(tc, test_facing_away_recovers_forward_and_back);
    tcase_add_test(tc, test_drive_limits_scale_the_speed);
    tcase_add_test(tc, test_drive_keeps_room_for_the_compensator);
    tcase_add_test(tc, test_params_and_inputs_checked);
    tcase_add_test(tc, test_deterministic);
    tcase_add_test(tc, test_parts_switch_off);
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
    return failed == 0 ? 0 : 1;
}
