/* Batch mode: the real controller core closed around the plant. Expectations are physical:
 * convergence onto a circle, a straight reversing chain staying straight, determinism,
 * encoder sensors agreeing with ideal ones, jackknife detection, result contract fields. */
#include <check.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "marv_sim/batch.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

static marv_sim_scenario parse_one(const char *json)
{
    marv_sim_scenario_set set;
    marv_sim_scenario sc;
    char err[512];
    int rc = marv_sim_scenario_parse(json, strlen(json), "test", &set, err, sizeof(err));
    ck_assert_msg(rc == 0, "parse: %s", err);
    ck_assert_uint_eq(set.count, 1);
    sc = set.cases[0];
    marv_sim_scenario_set_free(&set);
    return sc;
}

static marv_sim_result run(const marv_sim_scenario *sc)
{
    marv_sim_result r;
    char err[512];
    int rc = marv_sim_batch_run(sc, NULL, &r, err, sizeof(err));
    ck_assert_msg(rc == 0, "run: %s", err);
    return r;
}

/* Circle r = 3 m, counter-clockwise; speed -0.35: the point travels clockwise (decreasing t).
 * At (3, 0) the travel direction is -y; a reversing chain faces +y (heading 90 deg). */
static const char *CIRCLE =
    "{\"name\":\"circle\",\"path\":{\"type\":\"circle\",\"r_m\":3.0},\"speed_mps\":-0.35,"
    "\"duration_s\":80,\"initial\":{\"x_m\":3.3,\"y_m\":0.0,\"heading_deg\":90.0,"
    "\"gamma1_deg\":0.0,\"gamma2_deg\":0.0},\"method\":\"paper\"}";

START_TEST(test_circle_converges)
{
    marv_sim_scenario sc = parse_one(CIRCLE);
    marv_sim_result r = run(&sc);
    const double lap = 2.0 * M_PI * 3.0;
    ck_assert_int_eq(r.jackknife, 0);
    ck_assert_int_eq(r.final_mode, MARV_MODE_FOLLOWING);
    ck_assert_msg(r.rms_cross_track_m < 0.02, "rms %g", r.rms_cross_track_m);
    ck_assert_msg(r.final_cross_track_m < 0.02, "final %g", r.final_cross_track_m);
    /* started 0.3 m outside: the error shrank by more than 10x */
    ck_assert(r.final_cross_track_m < 0.03);
    /* the closest point travelled ~0.35 m/s * 80 s = 28 m backwards along the parameter
     * (speed < 0 -> decreasing t -> negative progress), i.e. about 1.5 laps */
    ck_assert_msg(r.progress_m < -0.8 * 0.35 * 80.0 && r.progress_m > -1.1 * 0.35 * 80.0,
                  "progress %g (lap %g)", r.progress_m, lap);
    ck_assert_double_eq_tol(r.sim_time_s, 80.0, 1e-9);
    ck_assert_uint_eq(r.control_steps, 800);
    ck_assert_int_eq(r.completed, 1);
    /* the tractor reverses: its mean speed is about the path speed (the chain is rigid) */
    ck_assert_msg(r.mean_abs_u0_mps > 0.25 && r.mean_abs_u0_mps < 0.5, "u %g", r.mean_abs_u0_mps);
}
END_TEST

START_TEST(test_straight_line_stays_straight)
{
    /* a line along +x; speed -0.35 => the point travels towards -x; a reversing chain faces
     * +x (heading 0). Aligned on the line, nothing should turn. */
    marv_sim_scenario sc = parse_one(
        "{\"name\":\"line\",\"path\":{\"type\":\"line\",\"x0_m\":0,\"y0_m\":0,\"heading_deg\":0},"
        "\"speed_mps\":-0.35,\"duration_s\":30,\"initial\":{\"x_m\":0,\"y_m\":0,\"heading_deg\":0,"
        "\"gamma1_deg\":0,\"gamma2_deg\":0},\"method\":\"paper\"}");
    marv_sim_result r = run(&sc);
    ck_assert_int_eq(r.jackknife, 0);
    ck_assert_msg(r.max_abs_gamma_deg[0] < 0.01 && r.max_abs_gamma_deg[1] < 0.01, "%g %g",
                  r.max_abs_gamma_deg[0], r.max_abs_gamma_deg[1]);
    ck_assert(r.max_cross_track_m < 1e-3);
    /* travelled ~0.35 * 30 = 10.5 m minus the start-up of the velocity loop */
    ck_assert_msg(r.progress_m < -9.5 && r.progress_m > -10.6, "progress %g", r.progress_m);
}
END_TEST

/* The completion rule on hand-made outcomes: no jackknife, not stopped by the supervisor, and
 * >= 70 % of |speed| x duration travelled in the direction of the speed's sign. */
START_TEST(test_completed_rule)
{
    /* 0.35 m/s x 30 s = 10.5 m; 70 % of it = 7.35 m */
    ck_assert_int_eq(marv_sim_result_completed(0, MARV_MODE_FOLLOWING, -10.5, -0.35, 30.0), 1);
    ck_assert_int_eq(marv_sim_result_completed(0, MARV_MODE_FOLLOWING, -7.36, -0.35, 30.0), 1);
    ck_assert_int_eq(marv_sim_result_completed(0, MARV_MODE_FOLLOWING, -7.34, -0.35, 30.0), 0);
    ck_assert_int_eq(marv_sim_result_completed(0, MARV_MODE_DONE, 7.36, 0.35, 30.0), 1);
    /* the wrong way along the path: as far, but with the other sign */
    ck_assert_int_eq(marv_sim_result_completed(0, MARV_MODE_FOLLOWING, 10.5, -0.35, 30.0), 0);
    ck_assert_int_eq(marv_sim_result_completed(0, MARV_MODE_FOLLOWING, -10.5, 0.35, 30.0), 0);
    /* far enough, but jackknifed or stopped by the supervisor */
    ck_assert_int_eq(marv_sim_result_completed(1, MARV_MODE_FOLLOWING, -10.5, -0.35, 30.0), 0);
    ck_assert_int_eq(marv_sim_result_completed(0, MARV_MODE_FAULT, -10.5, -0.35, 30.0), 0);
    /* no speed or no duration: nothing to complete */
    ck_assert_int_eq(marv_sim_result_completed(0, MARV_MODE_FOLLOWING, 0.0, 0.0, 30.0), 0);
    ck_assert_int_eq(marv_sim_result_completed(0, MARV_MODE_FOLLOWING, -1.0, -0.35, 0.0), 0);
    ck_assert_int_eq(marv_sim_result_completed(0, MARV_MODE_FOLLOWING, NAN, -0.35, 30.0), 0);
}
END_TEST

static const char *LINE_30S =
    "{\"name\":\"line\",\"path\":{\"type\":\"line\",\"x0_m\":0,\"y0_m\":0,\"heading_deg\":0},"
    "\"speed_mps\":-0.35,\"duration_s\":30,\"initial\":{\"x_m\":0,\"y_m\":0,\"heading_deg\":0,"
    "\"gamma1_deg\":0,\"gamma2_deg\":0},\"method\":\"paper\"}";

/* A straight line at 0.35 m/s for 30 s: the chain, aligned, travels ~0.35 x 30 = 10.5 m (less
 * the velocity loop's start-up), far more than 70 % of it (7.35 m): completed. */
START_TEST(test_completed_straight_line)
{
    marv_sim_scenario sc = parse_one(LINE_30S);
    marv_sim_result r = run(&sc);
    ck_assert_int_eq(r.jackknife, 0);
    ck_assert_int_ne(r.final_mode, MARV_MODE_FAULT);
    ck_assert_msg(r.progress_m < -9.5, "progress %g", r.progress_m);
    ck_assert_int_eq(r.completed, 1);
}
END_TEST

/* The supervisor stops the run: the chain starts with gamma1 = 30 deg, the supervisor's guard
 * is at 20 deg and the plant's at 90 deg, so the guard trips at once (no jackknife of the
 * plant): not completed. */
START_TEST(test_not_completed_when_stopped)
{
    marv_sim_scenario sc = parse_one(LINE_30S);
    marv_sim_result r;
    sc.mission.initial.gamma_deg[1] = 30.0;
    sc.mission.limits.jackknife_deg = 20.0;
    r = run(&sc);
    ck_assert_int_eq(r.jackknife, 0);
    ck_assert_int_eq(r.final_mode, MARV_MODE_FAULT);
    ck_assert_msg(fabs(r.progress_m) < 0.5, "progress %g", r.progress_m);
    ck_assert_int_eq(r.completed, 0);
}
END_TEST

/* Too short: a 5-m polyline backed from its first waypoint to its last ("drive":"reverse",
 * speed +0.35). In 30 s the chain could travel 10.5 m, and 70 % of it (7.35 m) is more than the
 * whole path: not completed although it ends on the last waypoint without a fault. In 18 s
 * 70 % is 4.41 m, less than the 5 m it travels: completed. Going the other way (no "drive",
 * speed -0.35: towards decreasing parameter, and the first waypoint is that end already) it
 * stays put: progress 0, not completed. */
START_TEST(test_not_completed_when_too_short)
{
    marv_sim_scenario sc = parse_one(
        "{\"name\":\"short\",\"path\":{\"type\":\"polyline\",\"points\":[[0,0],[5,0]]},"
        "\"speed_mps\":0.35,\"drive\":\"reverse\",\"duration_s\":30,"
        "\"initial\":{\"x_m\":0,\"y_m\":0,\"heading_deg\":180},\"method\":\"paper\"}");
    marv_sim_result r = run(&sc);
    ck_assert_int_eq(r.jackknife, 0);
    ck_assert_int_ne(r.final_mode, MARV_MODE_FAULT);
    ck_assert_msg(fabs(r.progress_m - 5.0) < 0.05, "progress %g", r.progress_m);
    ck_assert_int_eq(r.completed, 0);

    sc.mission.duration_s = 18.0;
    r = run(&sc);
    ck_assert_int_eq(r.jackknife, 0);
    ck_assert_msg(r.progress_m > 4.41, "progress %g", r.progress_m);
    ck_assert_int_eq(r.completed, 1);

    sc.mission.duration_s = 30.0;
    sc.mission.drive = MARV_DRIVE_AUTO;
    sc.mission.speed_mps = -0.35;
    r = run(&sc);
    ck_assert_msg(fabs(r.progress_m) < 0.01, "progress %g", r.progress_m);
    ck_assert_int_eq(r.completed, 0);
}
END_TEST

START_TEST(test_deterministic)
{
    marv_sim_scenario sc = parse_one(CIRCLE);
    marv_sim_result a = run(&sc), b = run(&sc);
    ck_assert(memcmp(&a.rms_cross_track_m, &b.rms_cross_track_m, sizeof(double)) == 0);
    ck_assert(memcmp(a.max_abs_gamma_deg, b.max_abs_gamma_deg, sizeof(a.max_abs_gamma_deg)) == 0);
    ck_assert(a.progress_m == b.progress_m);
}
END_TEST

START_TEST(test_encoders_agree_with_ideal)
{
    /* Dead reckoning from 76,600-tick encoders and 12-bit hitch encoders over 80 s: the
     * outcome is close to the ideal sensor's (odometry drift only, no noise). */
    marv_sim_scenario sc = parse_one(CIRCLE);
    marv_sim_result ideal = run(&sc), enc;
    sc.sensors = MARV_SIM_SENSORS_ENCODERS;
    enc = run(&sc);
    ck_assert_int_eq(enc.jackknife, 0);
    ck_assert_int_eq(enc.final_mode, MARV_MODE_FOLLOWING);
    ck_assert_msg(fabs(enc.max_abs_gamma_deg[0] - ideal.max_abs_gamma_deg[0]) < 3.0, "%g vs %g",
                  enc.max_abs_gamma_deg[0], ideal.max_abs_gamma_deg[0]);
    ck_assert_msg(enc.rms_cross_track_m < 0.1, "rms %g", enc.rms_cross_track_m);
}
END_TEST

START_TEST(test_jackknife_stops_run)
{
    /* The chain faces the travel direction (heading -90 at (3,0) where the point moves -y):
     * it must turn around; with a 45 deg jackknife limit this is reported as a jackknife and
     * the run stops at that instant. */
    marv_sim_scenario sc = parse_one(CIRCLE);
    marv_sim_result r;
    sc.mission.initial.heading_deg = -90.0;
    sc.mission.initial.x_m = 3.0;
    sc.jackknife_deg = 45.0;                /* the plant's threshold */
    sc.mission.limits.jackknife_deg = 45.0; /* and the supervisor's (one key set both) */
    r = run(&sc);
    ck_assert_int_eq(r.jackknife, 1);
    ck_assert(r.jackknife_time_s > 0.0 && r.jackknife_time_s < 80.0);
    ck_assert_double_eq_tol(r.sim_time_s, r.jackknife_time_s, 1e-12);
    ck_assert_int_eq(r.completed, 0);
    ck_assert(r.max_abs_gamma_deg[0] >= 45.0 || r.max_abs_gamma_deg[1] >= 45.0);
    ck_assert(r.max_abs_gamma_deg[0] < 46.0 && r.max_abs_gamma_deg[1] < 46.0);
}
END_TEST

START_TEST(test_fixed_method_keeps_gains)
{
    marv_sim_scenario sc = parse_one(CIRCLE);
    marv_sim_result fixed, paper;
    paper = run(&sc);
    sc.mission.method = MARV_MISSION_METHOD_FIXED;
    fixed = run(&sc);
    ck_assert_uint_eq(fixed.gain_active_steps, 0);
    ck_assert_double_eq(fixed.min_K1, 0.8f);
    ck_assert_double_eq(fixed.min_ku, 4.0f);
    /* with the paper method the start-up turn lowers the gains */
    ck_assert_uint_gt(paper.gain_active_steps, 0);
    ck_assert(paper.min_ku < 4.0);
}
END_TEST

START_TEST(test_result_json_contract)
{
    marv_sim_scenario sc = parse_one(CIRCLE);
    marv_sim_result r = run(&sc);
    char buf[4096];
    const char *keys[] = {"\"name\": \"circle\"", "\"method\": \"paper\"", "\"jackknife\": false",
                          "\"jackknife_time_s\": null", "\"max_abs_gamma_deg\": [",
                          "\"rms_cross_track_m\": ", "\"final_cross_track_m\": ",
                          "\"progress_m\": ", "\"sim_time_s\": 80.000"};
    size_t i;
    ck_assert_int_gt(marv_sim_result_json(&r, buf, sizeof(buf)), 0);
    for (i = 0; i < sizeof(keys) / sizeof(keys[0]); ++i) {
        ck_assert_msg(strstr(buf, keys[i]) != NULL, "missing %s in %s", keys[i], buf);
    }
    /* completed: appended after every earlier field (then the diagnostics of method best) */
    ck_assert_msg(strstr(buf, "\"mean_abs_u0_mps\": ") < strstr(buf, "\"completed\": true,"), "%s",
                  buf);
    ck_assert_msg(strstr(buf, "\"completed\": true,") < strstr(buf, "\"forward_steps\": 0, "
                                                                  "\"recoveries\": 0, "),
                  "%s", buf);
    r.completed = 0;
    ck_assert_int_gt(marv_sim_result_json(&r, buf, sizeof(buf)), 0);
    ck_assert_msg(strstr(buf, "\"completed\": false,") != NULL, "%s", buf);
    /* JSON has no inf or nan: a non-finite figure is null, and the rest stays as it was */
    r.min_K1 = INFINITY;
    r.rms_cross_track_m = NAN;
    r.max_abs_gamma_deg[0] = -INFINITY;
    ck_assert_int_gt(marv_sim_result_json(&r, buf, sizeof(buf)), 0);
    ck_assert_msg(strstr(buf, "\"min_K1\": null,") != NULL, "%s", buf);
    ck_assert_msg(strstr(buf, "\"rms_cross_track_m\": null,") != NULL, "%s", buf);
    ck_assert_msg(strstr(buf, "\"max_abs_gamma_deg\": [null, ") != NULL, "%s", buf);
    ck_assert_msg(strstr(buf, "inf") == NULL && strstr(buf, "nan") == NULL, "%s", buf);
    ck_assert_msg(strstr(buf, "\"sim_time_s\": 80.000") != NULL, "%s", buf);
    /* a huge finite figure is written whole (exponent form), not cut off */
    r.progress_m = -1.5e300;
    ck_assert_int_gt(marv_sim_result_json(&r, buf, sizeof(buf)), 0);
    ck_assert_msg(strstr(buf, "\"progress_m\": -1.500000000e+300,") != NULL, "%s", buf);
}
END_TEST

START_TEST(test_config_mapping)
{
    marv_sim_scenario sc = parse_one(
        "{\"name\":\"m\",\"path\":{\"type\":\"lemniscate\",\"a_m\":2.0},\"speed_mps\":-0.35,"
        "\"duration_s\":10,\"initial\":{\"x_m\":2,\"y_m\":0,\"heading_deg\":90},"
        "\"method\":\"paper_rad\",\"saturation\":\"curvature\",\"limits\":{\"u_mps\":0.5,\"w_dps\":null},"
        "\"jackknife_deg\":80}");
    marv_mission_params mp;
    marv_controller_config cfg;
    char err[256];
    ck_assert_int_eq(marv_sim_mission_config(&sc, &mp, &cfg, err, sizeof(err)), MARV_OK);
    ck_assert_int_eq(cfg.gains.method, MARV_GAINS_PAPER);
    ck_assert_int_eq(cfg.gains.unit, MARV_GAINS_UNIT_RAD);
    ck_assert_int_eq(cfg.sup.saturation, MARV_SAT_CURVATURE);
    ck_assert_float_eq(cfg.sup.u_max_mps, 0.5f);
    ck_assert(cfg.sup.w_max_rps >= 100.0f); /* null: effectively no limit */
    ck_assert_float_eq_tol(cfg.sup.jackknife_limit_rad, (float)(80.0 * M_PI / 180.0), 1e-6f);
    ck_assert_float_eq_tol(cfg.speed_mps, -0.35f, 1e-7f);
    ck_assert_uint_eq(cfg.period_ms, 100u);
    ck_assert_int_eq(cfg.path.type, MARV_PATH_LEMNISCATE);
}
END_TEST

/* Counts the control steps commanding the tractor backwards / forwards. */
typedef struct {
    int backwards, forwards;
} direction_count;

static void count_direction(void *ctx, const marv_sim_step_info *si)
{
    direction_count *d = (direction_count *)ctx;
    if (si->t_s > 27.0) {
        return; /* about the end of the path: then the controller holds the end point */
    }
    if (si->ctrl->enable && si->ctrl->u0_cmd < -0.01f) {
        d->backwards++;
    } else if (si->ctrl->enable && si->ctrl->u0_cmd > 0.01f) {
        d->forwards++;
    }
}

/* A polyline backed from its first waypoint to its last: "drive": "reverse" with a POSITIVE
 * speed (towards increasing path parameter). The chain starts at the first waypoint facing
 * -x (the rear point leads along +x). Path length 3 + sqrt(4.25) + sqrt(5) + 2.5 = 9.798 m. */
static const char *POLYLINE_REVERSE =
    "{\"name\":\"poly\",\"path\":{\"type\":\"polyline\",\"points\":[[0,0],[3,0],[5,0.5],[7,1.5],"
    "[9,3]]},\"speed_mps\":0.35,\"drive\":\"reverse\",\"duration_s\":40,"
    "\"initial\":{\"x_m\":0,\"y_m\":0,\"heading_deg\":180},\"method\":\"paper\"}";

START_TEST(test_polyline_reversed_first_to_last)
{
    const double length = 3.0 + sqrt(4.25) + sqrt(5.0) + 2.5;
    marv_sim_scenario sc = parse_one(POLYLINE_REVERSE);
    direction_count d = {0, 0};
    marv_sim_observer obs = {NULL, NULL, NULL, NULL, 0.0};
    marv_sim_result r;
    char err[512];
    obs.ctx = &d;
    obs.on_control = count_direction;
    ck_assert_int_eq(marv_sim_batch_run(&sc, &obs, &r, err, sizeof(err)), 0);
    ck_assert_int_eq(r.jackknife, 0);
    ck_assert_int_eq(r.final_mode, MARV_MODE_FOLLOWING);
    /* the whole path towards increasing parameter, ending on the last waypoint */
    ck_assert_msg(fabs(r.progress_m - length) < 0.05, "progress %g of %g", r.progress_m, length);
    ck_assert_msg(r.final_cross_track_m < 0.01, "final %g", r.final_cross_track_m);
    ck_assert_msg(r.max_cross_track_m < 0.1, "max %g", r.max_cross_track_m);
    /* reversing all the way: ~9.8 m at 0.35 m/s is 28 s of the 40 s; then it holds the end */
    ck_assert_msg(d.backwards >= 250 && d.forwards == 0, "back %d fwd %d", d.backwards, d.forwards);

    /* without "drive" only a negative speed reverses, and then towards decreasing parameter:
     * from the first waypoint that is the end of the path already, the chain stays put */
    sc.mission.drive = MARV_DRIVE_AUTO;
    sc.mission.speed_mps = -0.35;
    r = run(&sc);
    ck_assert_msg(fabs(r.progress_m) < 0.01, "progress %g", r.progress_m);
}
END_TEST

/* Encoder calibration is one physical fact for the sensor model and the controller: hitch
 * encoders mounted at 90 deg and -45 deg (whole counts), hitch 1 counting the other way, give
 * the same closed loop as encoders mounted at 0 counting + (the same hitch counts relative to
 * the zero; only the float rounding of the estimator's angle wrap differs, ~1e-7 rad). */
START_TEST(test_encoder_calibration_offsets_and_signs)
{
    marv_sim_scenario sc = parse_one(CIRCLE);
    marv_sim_result plain, mounted;
    sc.sensors = MARV_SIM_SENSORS_ENCODERS;
    plain = run(&sc);
    sc.mission.encoders.hitch_offset_deg[1] = 90.0;
    sc.mission.encoders.hitch_offset_deg[2] = -45.0;
    sc.mission.encoders.hitch_sign[1] = -1;
    mounted = run(&sc);
    ck_assert_int_eq(mounted.jackknife, 0);
    ck_assert_int_eq(mounted.final_mode, MARV_MODE_FOLLOWING);
    ck_assert_double_eq_tol(mounted.max_abs_gamma_deg[0], plain.max_abs_gamma_deg[0], 0.01);
    ck_assert_double_eq_tol(mounted.max_abs_gamma_deg[1], plain.max_abs_gamma_deg[1], 0.01);
    ck_assert_double_eq_tol(mounted.rms_cross_track_m, plain.rms_cross_track_m, 1e-4);
    ck_assert_double_eq_tol(mounted.progress_m, plain.progress_m, 1e-2);
}
END_TEST

static Suite *batch_suite(void)
{
    Suite *s = suite_create("batch");
    TCase *tc = tcase_create("closed_loop");
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, test_circle_converges);
    tcase_add_test(tc, test_straight_line_stays_straight);
    tcase_add_test(tc, test_completed_rule);
    tcase_add_test(tc, test_completed_straight_line);
    tcase_add_test(tc, test_not_completed_when_stopped);
    tcase_add_test(tc, test_not_completed_when_too_short);
    tcase_add_test(tc, test_deterministic);
    tcase_add_test(tc, test_encoders_agree_with_ideal);
    tcase_add_test(tc, test_jackknife_stops_run);
    tcase_add_test(tc, test_fixed_method_keeps_gains);
    tcase_add_test(tc, test_result_json_contract);
    tcase_add_test(tc, test_config_mapping);
    tcase_add_test(tc, test_polyline_reversed_first_to_last);
    tcase_add_test(tc, test_encoder_calibration_offsets_and_signs);
    suite_add_tcase(s, tc);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(batch_suite());
    int failed;
    srunner_run_all(sr, CK_NORMAL);
    failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}
