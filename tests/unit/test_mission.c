/* marv_mission: a mission -> controller configuration and start pose. Expectations are
 * hand-computed from the geometry (a straight chain, a right-angled one), the encoder
 * arithmetic (90 deg of 4096 counts is 1024) and the paper's values. */
#include <check.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "marv/marv_mission.h"

/* The paper's vehicle (L0 0.30, L1 0.455, L1_0 0.28, L2 0.455, b 0.20) on a lemniscate a = 2,
 * -0.35 m/s, 100 ms, filled field by field (not through any defaults of the module). */
static void paper_mission(marv_mission_params *m)
{
    int i;
    memset(m, 0, sizeof(*m));
    m->path.type = MARV_PATH_LEMNISCATE;
    m->path.a_m = 2.0f;
    m->speed_mps = -0.35f;
    m->drive = MARV_DRIVE_AUTO;
    m->duration_s = 90.0f;
    m->chain.n_trailers = 2;
    m->chain.L[1] = 0.455f;
    m->chain.L[2] = 0.455f;
    m->chain.Lh[0] = 0.30f;
    m->chain.Lh[1] = 0.28f;
    m->chain.b = 0.20f;
    m->chain.track_m = 0.33f;
    m->chain.wheel_radius_m = 0.0975f;
    m->theta[0] = 0.23882f;
    m->theta[1] = 0.23938f;
    m->theta[2] = 0.0038418f;
    m->theta[3] = 0.9435f;
    m->theta[4] = -0.007849f;
    m->theta[5] = 0.92249f;
    m->calib.wheel_ticks_per_rev = 76600u;
    m->calib.hitch_counts_per_rev = 4096u;
    for (i = 1; i <= 2; ++i) {
        m->calib.hitch_sign[i] = 1;
    }
    m->gains.K1 = 0.8f;
    m->gains.K2 = 0.8f;
    m->gains.ku = 4.0f;
    m->gains.kw = 4.0f;
    m->gains.lambda_K1 = 0.015f;
    m->gains.lambda_ku = 0.2f;
    m->gains.lambda_kw = 0.1f;
    m->gains.method = MARV_GAINS_PAPER;
    m->gains.unit = MARV_GAINS_UNIT_DEG;
    m->gains.sign = MARV_GAINS_SIGN_ABS;
    m->gains.update = MARV_GAINS_UPDATE_NOMINAL;
    m->gains.input = MARV_GAIN_INPUT_KINEMATIC;
    m->limits.u_enabled = 1;
    m->limits.u_max_mps = 0.75f;
    m->limits.w_enabled = 1;
    m->limits.w_max_rps = (float)(100.0 * M_PI / 180.0);
    m->limits.saturation = MARV_SAT_OFF;
    m->limits.jackknife_rad = (float)(M_PI / 2.0);
    m->period_ms = 100u;
    m->start.x_m = 2.0f;
    m->start.y_m = 0.0f;
    m->start.psi_N_rad = (float)(M_PI);
}

START_TEST(test_config_mapping)
{
    marv_mission_params m;
    marv_controller_config cfg;
    paper_mission(&m);
    m.gains.method = MARV_GAINS_FIXED;
    m.gains.unit = MARV_GAINS_UNIT_RAD;
    m.gains.update = MARV_GAINS_UPDATE_COMPOUND;
    m.gains.input = MARV_GAIN_INPUT_COMMAND;
    m.gains.K2 = 0.6f;
    m.gains.ku = 3.0f;
    m.theta[3] = 1.25f;
    m.limits.saturation = MARV_SAT_CURVATURE;
    m.limits.w_enabled = 0;
    m.limits.jackknife_rad = 1.0f;
    m.period_ms = 50u;
    m.drive = MARV_DRIVE_REVERSE;
    m.speed_mps = 0.35f;
    ck_assert_int_eq(marv_mission_controller_config(&m, &cfg), MARV_OK);
    ck_assert_int_eq(cfg.chain.n_trailers, 2);
    ck_assert_float_eq(cfg.chain.Lh[1], 0.28f);
    ck_assert_float_eq(cfg.chain.b, 0.20f);
    ck_assert_int_eq(cfg.path.type, MARV_PATH_LEMNISCATE);
    ck_assert_float_eq(cfg.speed_mps, 0.35f);
    ck_assert_int_eq(cfg.drive, MARV_DRIVE_REVERSE);
    ck_assert_uint_eq(cfg.period_ms, 50u);
    ck_assert_uint_eq(cfg.sup.period_ms, 50u);
    ck_assert_float_eq_tol(cfg.dyn.dt, 0.05f, 1e-9f);
    ck_assert_float_eq(cfg.dyn.theta4, 1.25f);
    ck_assert_float_eq(cfg.dyn.theta1, 0.23882f);
    ck_assert_float_eq(cfg.dyn.ku, 3.0f);
    ck_assert_float_eq(cfg.gains.ku, 3.0f);
    ck_assert_float_eq(cfg.gains.K2, 0.6f);
    ck_assert_int_eq(cfg.gains.method, MARV_GAINS_FIXED);
    ck_assert_int_eq(cfg.gains.unit, MARV_GAINS_UNIT_RAD);
    ck_assert_int_eq(cfg.gains.update, MARV_GAINS_UPDATE_COMPOUND);
    ck_assert_int_eq(cfg.gains.n_trailers, 2);
    ck_assert_int_eq(cfg.gain_input, MARV_GAIN_INPUT_COMMAND);
    ck_assert_int_eq(cfg.sup.saturation, MARV_SAT_CURVATURE);
    ck_assert_float_eq(cfg.sup.u_max_mps, 0.75f);
    ck_assert_float_eq(cfg.sup.w_max_rps, MARV_MISSION_NO_LIMIT); /* null: no limit */
    ck_assert_float_eq(cfg.sup.jackknife_limit_rad, 1.0f);
    ck_assert_uint_eq(cfg.est.n_hitches, 2u);
    ck_assert_float_eq(cfg.est.wheel_radius_m, 0.0975f);
    ck_assert_float_eq(cfg.est.track_width_m, 0.33f);
    ck_assert_uint_eq(cfg.est.ticks_per_rev, 76600u);
    ck_assert_uint_eq(cfg.est.hitch_resolution, 4096u);
    /* the rest keeps the controller's defaults */
    ck_assert_int_eq(cfg.use_dynamic, 1);
}
END_TEST

START_TEST(test_polyline_and_line_paths)
{
    marv_mission_params m;
    marv_controller_config cfg;
    marv_path_point pt;
    paper_mission(&m);
    m.path.type = MARV_PATH_POLYLINE;
    m.path.n_points = 3;
    m.path.x_m[1] = 3.0f;
    m.path.x_m[2] = 3.0f;
    m.path.y_m[2] = 4.0f;
    ck_assert_int_eq(marv_mission_controller_config(&m, &cfg), MARV_OK);
    ck_assert_int_eq(cfg.path.type, MARV_PATH_POLYLINE);
    ck_assert_float_eq_tol(marv_path_length(&cfg.path), 7.0f, 1e-5f); /* 3 + 4 */
    paper_mission(&m);
    m.path.type = MARV_PATH_LINE;
    m.path.x0_m = 1.0f;
    m.path.heading_rad = (float)(M_PI / 2.0);
    ck_assert_int_eq(marv_mission_controller_config(&m, &cfg), MARV_OK);
    ck_assert_int_eq(marv_path_eval(&cfg.path, 2.0f, &pt), MARV_OK);
    ck_assert_float_eq_tol(pt.x, 1.0f, 1e-6f);
    ck_assert_float_eq_tol(pt.y, 2.0f, 1e-6f);
}
END_TEST

START_TEST(test_hitch_zero_counts_and_signs)
{
    marv_mission_params m;
    marv_controller_config cfg;
    paper_mission(&m);
    /* 90 deg of 4096 counts per revolution is a quarter: 1024; -90 deg wraps to 3072 */
    m.calib.hitch_offset_rad[1] = (float)(M_PI / 2.0);
    m.calib.hitch_offset_rad[2] = (float)(-M_PI / 2.0);
    m.calib.hitch_sign[2] = -1;
    ck_assert_int_eq(marv_mission_controller_config(&m, &cfg), MARV_OK);
    ck_assert_uint_eq(cfg.est.hitch_zero[0], 1024u);
    ck_assert_uint_eq(cfg.est.hitch_zero[1], 3072u);
    ck_assert_int_eq(cfg.est.hitch_sign[0], 1);
    ck_assert_int_eq(cfg.est.hitch_sign[1], -1);
    /* 405 deg = one turn + 45 deg: 512; 180 deg at 16384 counts: 8192; 0: 0 */
    m.calib.hitch_offset_rad[1] = (float)(405.0 * M_PI / 180.0);
    m.calib.hitch_offset_rad[2] = 0.0f;
    ck_assert_int_eq(marv_mission_controller_config(&m, &cfg), MARV_OK);
    ck_assert_uint_eq(cfg.est.hitch_zero[0], 512u);
    ck_assert_uint_eq(cfg.est.hitch_zero[1], 0u);
    m.calib.hitch_counts_per_rev = 16384u;
    m.calib.hitch_offset_rad[2] = (float)M_PI;
    ck_assert_int_eq(marv_mission_controller_config(&m, &cfg), MARV_OK);
    ck_assert_uint_eq(cfg.est.hitch_zero[1], 8192u);
    /* rounded to the nearest count: 0.75 of a count -> 1, 0.25 -> 0, -0.25 -> 0 */
    m.calib.hitch_counts_per_rev = 4096u;
    m.calib.hitch_offset_rad[1] = (float)(2.0 * M_PI * 0.75 / 4096.0);
    m.calib.hitch_offset_rad[2] = (float)(2.0 * M_PI * 0.25 / 4096.0);
    ck_assert_int_eq(marv_mission_controller_config(&m, &cfg), MARV_OK);
    ck_assert_uint_eq(cfg.est.hitch_zero[0], 1u);
    ck_assert_uint_eq(cfg.est.hitch_zero[1], 0u);
    m.calib.hitch_offset_rad[2] = (float)(-2.0 * M_PI * 0.25 / 4096.0);
    ck_assert_int_eq(marv_mission_controller_config(&m, &cfg), MARV_OK);
    ck_assert_uint_eq(cfg.est.hitch_zero[1], 0u);
}
END_TEST

START_TEST(test_max_tick_step_rule)
{
    marv_mission_params m;
    marv_controller_config cfg;
    paper_mission(&m);
    /* 2 x 2 m/s x 0.1 s / (2 pi 0.0975 m) x 76600 ticks = 50015.46 ticks */
    ck_assert_int_eq(marv_mission_controller_config(&m, &cfg), MARV_OK);
    ck_assert_uint_ge(cfg.est.max_tick_step, 50014u);
    ck_assert_uint_le(cfg.est.max_tick_step, 50016u);
    /* a coarse encoder: 500 ticks -> 326 per period, raised to the floor of 1000 */
    m.calib.wheel_ticks_per_rev = 500u;
    ck_assert_int_eq(marv_mission_controller_config(&m, &cfg), MARV_OK);
    ck_assert_uint_eq(cfg.est.max_tick_step, 1000u);
}
END_TEST

/* Straight chain at heading 0 with the point b behind the last axle at (xc, yc): the tractor is
 * b + L2 + L1_0 + L1 + L0 ahead along +x. */
START_TEST(test_start_pose_straight)
{
    marv_mission_params m;
    marv_controller_config cfg;
    marv_pose tr;
    marv_real g[MARV_MAX_TRAILERS + 1];
    paper_mission(&m);
    m.start.x_m = 1.0f;
    m.start.y_m = 2.0f;
    m.start.psi_N_rad = 0.0f;
    ck_assert_int_eq(marv_mission_controller_config(&m, &cfg), MARV_OK);
    ck_assert_int_eq(marv_mission_start_pose(&m, &cfg, &tr, g), MARV_OK);
    ck_assert_float_eq_tol(tr.x, 1.0f + 0.20f + 0.455f + 0.28f + 0.455f + 0.30f, 1e-5f);
    ck_assert_float_eq_tol(tr.y, 2.0f, 1e-6f);
    ck_assert_float_eq_tol(tr.psi, 0.0f, 1e-6f);
    ck_assert_float_eq(g[0], 0.0f);
    ck_assert_float_eq(g[1], 0.0f);
    /* driving forward does not move the start: `initial` is the point b behind the axle */
    m.drive = MARV_DRIVE_FORWARD;
    ck_assert_int_eq(marv_mission_controller_config(&m, &cfg), MARV_OK);
    ck_assert_int_eq(marv_mission_start_pose(&m, &cfg, &tr, g), MARV_OK);
    ck_assert_float_eq_tol(tr.x, 2.69f, 1e-5f);
}
END_TEST

/* psi_2 = 0, gamma_2 = 90 deg, gamma_1 = 0: axle 2 at xc + b; hitch 2 L2 further along +x;
 * trailer 1 and the tractor point along +y: axle 1 = hitch 2 + L1_0 y, hitch 1 = axle 1 +
 * L1 y, tractor = hitch 1 + L0 y: (xc + 0.655, yc + 1.035), heading 90 deg. */
START_TEST(test_start_pose_right_angle)
{
    marv_mission_params m;
    marv_controller_config cfg;
    marv_pose tr;
    marv_real g[MARV_MAX_TRAILERS + 1];
    paper_mission(&m);
    m.start.x_m = -1.0f;
    m.start.y_m = 0.5f;
    m.start.psi_N_rad = 0.0f;
    m.start.gamma_rad[2] = (float)(M_PI / 2.0);
    ck_assert_int_eq(marv_mission_controller_config(&m, &cfg), MARV_OK);
    ck_assert_int_eq(marv_mission_start_pose(&m, &cfg, &tr, g), MARV_OK);
    ck_assert_float_eq_tol(tr.x, -1.0f + 0.655f, 1e-5f);
    ck_assert_float_eq_tol(tr.y, 0.5f + 1.035f, 1e-5f);
    ck_assert_float_eq_tol(tr.psi, (float)(M_PI / 2.0), 1e-6f);
    ck_assert_float_eq_tol(g[2], (float)(M_PI / 2.0), 1e-7f);
    ck_assert_float_eq(g[1], 0.0f);
}
END_TEST

/* The controller started from the mission sees its control point where the mission put it. */
START_TEST(test_start_pose_feeds_the_controller)
{
    marv_mission_params m;
    marv_controller_config cfg;
    marv_controller c;
    marv_controller_inputs in;
    marv_controller_outputs out;
    marv_pose tr;
    marv_real g[MARV_MAX_TRAILERS + 1];
    paper_mission(&m); /* the point at (2, 0), psi_2 = 180 deg */
    m.start.gamma_rad[1] = 0.1f;
    m.start.gamma_rad[2] = -0.2f;
    ck_assert_int_eq(marv_mission_controller_config(&m, &cfg), MARV_OK);
    ck_assert_int_eq(marv_mission_start_pose(&m, &cfg, &tr, g), MARV_OK);
    ck_assert_int_eq(marv_controller_init(&c, &cfg, 0u, &tr, g, NULL, NULL), MARV_OK);
    ck_assert_int_eq(marv_controller_start(&c), MARV_OK);
    memset(&in, 0, sizeof(in));
    in.ideal = 1;
    in.x0 = tr.x;
    in.y0 = tr.y;
    in.psi0 = tr.psi;
    in.gamma[1] = g[1];
    in.gamma[2] = g[2];
    ck_assert_int_eq(marv_controller_step(&c, 100u, &in, &out), MARV_OK);
    ck_assert_float_eq_tol(out.xc, 2.0f, 1e-5f);
    ck_assert_float_eq_tol(out.yc, 0.0f, 1e-5f);
    ck_assert_float_eq_tol(out.est.psi[2], (float)M_PI, 1e-5f);
}
END_TEST

START_TEST(test_rejects_each_invalid_field)
{
    marv_mission_params m;
    marv_controller_config cfg;
    marv_pose tr;
    marv_real g[MARV_MAX_TRAILERS + 1];
#define REJECT(edit, code)                                                                    \
    do {                                                                                      \
        paper_mission(&m);                                                                    \
        edit;                                                                                 \
        ck_assert_int_eq(marv_mission_controller_config(&m, &cfg), (code));                   \
    } while (0)
    paper_mission(&m);
    ck_assert_int_eq(marv_mission_validate(&m), MARV_OK);
    REJECT(m.path.type = MARV_PATH_NONE, MARV_MISSION_E_PATH_TYPE);
    REJECT(m.path.type = (marv_path_type)9, MARV_MISSION_E_PATH_TYPE);
    REJECT((m.path.type = MARV_PATH_POLYLINE, m.path.n_points = 1), MARV_MISSION_E_POINTS);
    REJECT((m.path.type = MARV_PATH_POLYLINE, m.path.n_points = 33), MARV_MISSION_E_POINTS);
    REJECT((m.path.type = MARV_PATH_POLYLINE, m.path.n_points = 2), MARV_PATH_E_ZERO_SEGMENT);
    REJECT(m.path.a_m = -1.0f, MARV_PATH_E_A);
    REJECT(m.speed_mps = 0.0f, MARV_MISSION_E_SPEED);
    REJECT(m.speed_mps = 2.5f, MARV_MISSION_E_SPEED);
    REJECT(m.speed_mps = NAN, MARV_MISSION_E_SPEED);
    REJECT(m.drive = (marv_drive)3, MARV_MISSION_E_DRIVE);
    REJECT(m.duration_s = 0.0f, MARV_MISSION_E_DURATION);
    REJECT(m.period_ms = 0u, MARV_MISSION_E_PERIOD);
    REJECT(m.period_ms = 10001u, MARV_MISSION_E_PERIOD);
    REJECT(m.calib.wheel_ticks_per_rev = 0u, MARV_MISSION_E_TICKS);
    REJECT(m.calib.hitch_counts_per_rev = 1u, MARV_MISSION_E_HITCH_RES);
    REJECT(m.calib.hitch_counts_per_rev = 16777217u, MARV_MISSION_E_HITCH_RES);
    REJECT(m.calib.hitch_offset_rad[2] = INFINITY, MARV_MISSION_E_HITCH_OFFSET);
    REJECT(m.calib.hitch_sign[1] = 0, MARV_MISSION_E_HITCH_SIGN);
    REJECT(m.limits.u_enabled = 2, MARV_MISSION_E_LIMIT_FLAG);
    REJECT(m.start.y_m = NAN, MARV_MISSION_E_START);
    REJECT(m.start.gamma_rad[2] = INFINITY, MARV_MISSION_E_START);
    REJECT(m.chain.n_trailers = 0, MARV_CHAIN_E_N);
    REJECT(m.chain.L[2] = 0.0f, MARV_CHAIN_E_L(2));
    REJECT(m.theta[0] = 0.0f, MARV_DYN_E_THETA1);
    REJECT(m.theta[5] = NAN, MARV_DYN_E_THETA6);
    REJECT(m.gains.K1 = 0.0f, MARV_GAINS_E_K1);
    REJECT(m.gains.method = (marv_gains_method)5, MARV_GAINS_E_METHOD);
    REJECT(m.gains.input = (marv_gain_input)2, MARV_CTRL_E_GAIN_INPUT);
    REJECT(m.limits.jackknife_rad = 4.0f, MARV_SUP_E_JACKKNIFE_LIMIT);
    REJECT(m.limits.u_max_mps = -1.0f, MARV_SUP_E_U_MAX);
    REJECT(m.limits.saturation = (marv_saturation_mode)4, MARV_SUP_E_SATURATION);
    /* a disabled limit's value is not used */
    paper_mission(&m);
    m.limits.u_enabled = 0;
    m.limits.u_max_mps = -1.0f;
    ck_assert_int_eq(marv_mission_controller_config(&m, &cfg), MARV_OK);
#undef REJECT
    ck_assert_int_eq(marv_mission_controller_config(NULL, &cfg), MARV_E_NULL);
    ck_assert_int_eq(marv_mission_controller_config(&m, NULL), MARV_E_NULL);
    ck_assert_int_eq(marv_mission_validate(NULL), MARV_E_NULL);
    /* start pose: NULLs, a configuration of another chain, a non-finite start */
    paper_mission(&m);
    ck_assert_int_eq(marv_mission_controller_config(&m, &cfg), MARV_OK);
    ck_assert_int_eq(marv_mission_start_pose(NULL, &cfg, &tr, g), MARV_E_NULL);
    ck_assert_int_eq(marv_mission_start_pose(&m, &cfg, NULL, g), MARV_E_NULL);
    ck_assert_int_eq(marv_mission_start_pose(&m, &cfg, &tr, NULL), MARV_E_NULL);
    cfg.chain.n_trailers = 3;
    ck_assert_int_eq(marv_mission_start_pose(&m, &cfg, &tr, g), MARV_MISSION_E_CONFIG);
    cfg.chain.n_trailers = 2;
    m.start.psi_N_rad = NAN;
    ck_assert_int_eq(marv_mission_start_pose(&m, &cfg, &tr, g), MARV_MISSION_E_START);
    ck_assert_float_eq(tr.x, 0.0f);
}
END_TEST

static Suite *mission_suite(void)
{
    Suite *s = suite_create("mission");
    TCase *tc = tcase_create("mapping");
    tcase_add_test(tc, test_config_mapping);
    tcase_add_test(tc, test_polyline_and_line_paths);
    tcase_add_test(tc, test_hitch_zero_counts_and_signs);
    tcase_add_test(tc, test_max_tick_step_rule);
    tcase_add_test(tc, test_start_pose_straight);
    tcase_add_test(tc, test_start_pose_right_angle);
    tcase_add_test(tc, test_start_pose_feeds_the_controller);
    tcase_add_test(tc, test_rejects_each_invalid_field);
    suite_add_tcase(s, tc);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(mission_suite());
    int failed;
    srunner_run_all(sr, CK_NORMAL);
    failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}
