/* Scenario parser: the issue-4 example, defaults, cases files, the method table, canonical
 * JSON round trip, and one rejection test per kind, each message naming the key path. */
#include <check.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "marv_sim/scenario.h"

static const char *ISSUE_EXAMPLE =
    "{\n"
    "  \"name\": \"paper_a\",\n"
    "  \"path\": {\"type\": \"lemniscate\", \"a_m\": 2.0},\n"
    "  \"speed_mps\": -0.35,\n"
    "  \"duration_s\": 90,\n"
    "  \"initial\": {\"x_m\": 2.0, \"y_m\": 0.0, \"heading_deg\": -90.0,\n"
    "              \"gamma1_deg\": 0.0, \"gamma2_deg\": 0.0},\n"
    "  \"method\": \"paper\",\n"
    "  \"sensors\": \"ideal\",\n"
    "  \"limits\": {\"u_mps\": 0.75, \"w_dps\": 100.0},\n"
    "  \"seed\": 1\n"
    "}\n";

/* A minimal valid scenario with one extra member text spliced in (EXTRA is ", ..." or ""). */
static char *with(const char *extra)
{
    static char buf[4096];
    snprintf(buf, sizeof(buf),
             "{\"name\":\"t\",\"path\":{\"type\":\"circle\",\"r_m\":2},\"speed_mps\":-0.3,"
             "\"duration_s\":10,\"initial\":{\"x_m\":2,\"y_m\":0,\"heading_deg\":-90}%s}",
             extra);
    return buf;
}

static int parse(const char *text, marv_sim_scenario_set *set, char *err, size_t n)
{
    return marv_sim_scenario_parse(text, strlen(text), NULL, set, err, n);
}

/* The text must be rejected with exactly this message. */
static void reject_exact(const char *text, int code, const char *message)
{
    marv_sim_scenario_set set;
    char err[512];
    int rc = parse(text, &set, err, sizeof(err));
    ck_assert_msg(rc == code, "rc %d, want %d for: %s (%s)", rc, code, text, err);
    ck_assert_str_eq(err, message);
    ck_assert_ptr_null(set.cases);
    ck_assert_uint_eq(set.count, 0);
}

/* The text must be rejected as invalid; the message starts with "scenario error: PATH: ". */
static void reject_path(const char *text, const char *path)
{
    marv_sim_scenario_set set;
    char err[512], want[256];
    int rc = parse(text, &set, err, sizeof(err));
    snprintf(want, sizeof(want), "scenario error: %s: ", path);
    ck_assert_msg(rc == MARV_SIM_SCENARIO_E_INVALID, "accepted (rc %d): %s", rc, text);
    ck_assert_msg(strncmp(err, want, strlen(want)) == 0, "message '%s' does not start '%s'",
                  err, want);
}

START_TEST(test_issue_example)
{
    marv_sim_scenario_set set;
    char err[512];
    const marv_sim_scenario *sc;
    ck_assert_int_eq(parse(ISSUE_EXAMPLE, &set, err, sizeof(err)), 0);
    ck_assert_uint_eq(set.count, 1);
    sc = &set.cases[0];
    ck_assert_str_eq(sc->mission.name, "paper_a");
    ck_assert_int_eq(sc->mission.path.type, MARV_PATH_LEMNISCATE);
    ck_assert_double_eq(sc->mission.path.a_m, 2.0);
    ck_assert_double_eq(sc->mission.speed_mps, -0.35);
    ck_assert_double_eq(sc->mission.duration_s, 90.0);
    ck_assert_double_eq(sc->mission.initial.x_m, 2.0);
    ck_assert_double_eq(sc->mission.initial.y_m, 0.0);
    ck_assert_double_eq(sc->mission.initial.heading_deg, -90.0);
    ck_assert_double_eq(sc->mission.initial.gamma_deg[1], 0.0);
    ck_assert_int_eq(sc->mission.method, MARV_MISSION_METHOD_PAPER);
    ck_assert_int_eq(sc->sensors, MARV_SIM_SENSORS_IDEAL);
    ck_assert_int_eq(sc->mission.limits.u_enabled, 1);
    ck_assert_double_eq(sc->mission.limits.u_mps, 0.75);
    ck_assert_double_eq(sc->mission.limits.w_dps, 100.0);
    ck_assert_uint_eq(sc->seed, 1u);
    marv_sim_scenario_set_free(&set);
}
END_TEST

START_TEST(test_defaults_of_optional_keys)
{
    marv_sim_scenario_set set;
    char err[512];
    const marv_sim_scenario *sc;
    ck_assert_int_eq(parse(with(""), &set, err, sizeof(err)), 0);
    sc = &set.cases[0];
    ck_assert_int_eq(sc->mission.method, MARV_MISSION_METHOD_PAPER);
    ck_assert_int_eq(sc->sensors, MARV_SIM_SENSORS_IDEAL);
    ck_assert_int_eq(sc->mission.limits.u_enabled, 1);
    ck_assert_double_eq(sc->mission.limits.u_mps, 0.75);
    ck_assert_int_eq(sc->mission.limits.w_enabled, 1);
    ck_assert_double_eq(sc->mission.limits.w_dps, 100.0);
    ck_assert_uint_eq(sc->seed, 1u);
    ck_assert_int_eq(sc->mission.vehicle.n_trailers, 2);
    ck_assert_double_eq(sc->mission.vehicle.Lh[0], 0.30);
    ck_assert_double_eq(sc->mission.vehicle.L[1], 0.455);
    ck_assert_double_eq(sc->mission.vehicle.L[2], 0.455);
    ck_assert_double_eq(sc->mission.vehicle.Lh[1], 0.28);
    ck_assert_double_eq(sc->mission.vehicle.b_m, 0.20);
    ck_assert_double_eq(sc->mission.vehicle.track_m, 0.33);
    ck_assert_double_eq(sc->mission.vehicle.wheel_radius_m, 0.0975);
    ck_assert_double_eq(sc->plant_theta[3], 0.9435);
    ck_assert_double_eq(sc->mission.gains.K1, 0.8);
    ck_assert_double_eq(sc->mission.gains.K2, 0.8);
    ck_assert_double_eq(sc->mission.gains.ku, 4.0);
    ck_assert_double_eq(sc->mission.gains.kw, 4.0);
    ck_assert_double_eq(sc->mission.gains.lambda_K1, 0.015);
    ck_assert_double_eq(sc->mission.gains.lambda_ku, 0.2);
    ck_assert_double_eq(sc->mission.gains.lambda_kw, 0.1);
    ck_assert_int_eq(sc->mission.gains.gain_unit, MARV_GAINS_UNIT_DEG);
    ck_assert_int_eq(sc->mission.gains.gain_sign, MARV_GAINS_SIGN_ABS);
    ck_assert_int_eq(sc->mission.gains.gain_update, MARV_GAINS_UPDATE_NOMINAL);
    ck_assert_double_eq(sc->rk4_dt_s, 0.001);
    ck_assert_double_eq(sc->mission.control_dt_s, 0.1);
    ck_assert_int_eq(sc->mission.saturation, MARV_SAT_OFF);
    ck_assert_double_eq(sc->jackknife_deg, 90.0);
    ck_assert_double_eq(sc->hitch_noise_counts_std, 0.0);
    ck_assert_uint_eq(sc->mission.encoders.wheel_ticks_per_rev, 76600u);
    ck_assert_uint_eq(sc->mission.encoders.hitch_counts_per_rev, 4096u);
    marv_sim_scenario_set_free(&set);
}
END_TEST

START_TEST(test_all_optional_keys)
{
    marv_sim_scenario_set set;
    char err[512];
    const marv_sim_scenario *sc;
    const char *extra =
        ",\"method\":\"fixed\",\"sensors\":\"encoders\",\"limits\":{\"u_mps\":null,\"w_dps\":45},"
        "\"seed\":123456789,"
        "\"vehicle\":{\"n_trailers\":3,\"L0_m\":0.25,\"L_m\":[0.5,0.6,0.7],\"Lh_m\":[0.1,0.2],"
        "\"b_m\":0.1,\"track_m\":0.4,\"wheel_radius_m\":0.1,\"theta\":[1,2,3,4,5,6]},"
        "\"gains\":{\"K1\":1,\"K2\":2,\"ku\":3,\"kw\":5,\"lambda_K1\":0,\"lambda_ku\":0.5,"
        "\"lambda_kw\":0.25,\"gain_unit\":\"rad\",\"gain_sign\":\"positive\","
        "\"gain_update\":\"compound\"},"
        "\"sim\":{\"rk4_dt_s\":0.0005,\"control_dt_s\":0.05},\"saturation\":\"curvature\","
        "\"jackknife_deg\":80,\"noise\":{\"hitch_counts_std\":1.5},"
        "\"encoders\":{\"wheel_ticks_per_rev\":2000,\"hitch_counts_per_rev\":16384,"
        "\"hitch_offset_deg\":[1,-2,3]}";
    char text[4096];
    snprintf(text, sizeof(text), "%s", with(extra));
    /* gamma keys up to n_trailers = 3 */
    {
        char *p = strstr(text, "\"heading_deg\":-90");
        ck_assert_ptr_nonnull(p);
    }
    ck_assert_int_eq(parse(text, &set, err, sizeof(err)), 0);
    sc = &set.cases[0];
    ck_assert_int_eq(sc->mission.method, MARV_MISSION_METHOD_FIXED);
    ck_assert_int_eq(sc->sensors, MARV_SIM_SENSORS_ENCODERS);
    ck_assert_int_eq(sc->mission.limits.u_enabled, 0);
    ck_assert_int_eq(sc->mission.limits.w_enabled, 1);
    ck_assert_double_eq(sc->mission.limits.w_dps, 45.0);
    ck_assert_uint_eq(sc->seed, 123456789u);
    ck_assert_int_eq(sc->mission.vehicle.n_trailers, 3);
    ck_assert_double_eq(sc->mission.vehicle.Lh[0], 0.25);
    ck_assert_double_eq(sc->mission.vehicle.L[1], 0.5);
    ck_assert_double_eq(sc->mission.vehicle.L[3], 0.7);
    ck_assert_double_eq(sc->mission.vehicle.Lh[1], 0.1);
    ck_assert_double_eq(sc->mission.vehicle.Lh[2], 0.2);
    ck_assert_double_eq(sc->plant_theta[5], 6.0);
    ck_assert_double_eq(sc->mission.gains.kw, 5.0);
    ck_assert_double_eq(sc->mission.gains.lambda_K1, 0.0);
    ck_assert_int_eq(sc->mission.gains.gain_unit, MARV_GAINS_UNIT_RAD);
    ck_assert_int_eq(sc->mission.gains.gain_sign, MARV_GAINS_SIGN_POSITIVE);
    ck_assert_int_eq(sc->mission.gains.gain_update, MARV_GAINS_UPDATE_COMPOUND);
    ck_assert_double_eq(sc->rk4_dt_s, 0.0005);
    ck_assert_double_eq(sc->mission.control_dt_s, 0.05);
    ck_assert_int_eq(sc->mission.saturation, MARV_SAT_CURVATURE);
    ck_assert_double_eq(sc->jackknife_deg, 80.0);
    ck_assert_double_eq(sc->hitch_noise_counts_std, 1.5);
    ck_assert_uint_eq(sc->mission.encoders.wheel_ticks_per_rev, 2000u);
    ck_assert_uint_eq(sc->mission.encoders.hitch_counts_per_rev, 16384u);
    ck_assert_double_eq(sc->mission.encoders.hitch_offset_deg[3], 3.0);
    marv_sim_scenario_set_free(&set);
}
END_TEST

START_TEST(test_path_types)
{
    marv_sim_scenario_set set;
    char err[512];
    const char *line =
        "{\"name\":\"l\",\"path\":{\"type\":\"line\",\"x0_m\":1,\"y0_m\":-2,\"heading_deg\":30},"
        "\"speed_mps\":0.2,\"duration_s\":5,\"initial\":{\"x_m\":0,\"y_m\":0,\"heading_deg\":0,"
        "\"gamma1_deg\":5,\"gamma2_deg\":-7.5}}";
    const char *poly =
        "{\"name\":\"p\",\"path\":{\"type\":\"polyline\",\"points\":[[0,0],[1,0],[1,1.5]]},"
        "\"speed_mps\":0.2,\"duration_s\":5,\"initial\":{\"x_m\":0,\"y_m\":0,\"heading_deg\":0}}";
    ck_assert_int_eq(parse(line, &set, err, sizeof(err)), 0);
    ck_assert_int_eq(set.cases[0].mission.path.type, MARV_PATH_LINE);
    ck_assert_double_eq(set.cases[0].mission.path.x0_m, 1.0);
    ck_assert_double_eq(set.cases[0].mission.path.y0_m, -2.0);
    ck_assert_double_eq(set.cases[0].mission.path.heading_deg, 30.0);
    ck_assert_double_eq(set.cases[0].mission.initial.gamma_deg[2], -7.5);
    marv_sim_scenario_set_free(&set);
    ck_assert_int_eq(parse(poly, &set, err, sizeof(err)), 0);
    ck_assert_int_eq(set.cases[0].mission.path.type, MARV_PATH_POLYLINE);
    ck_assert_int_eq(set.cases[0].mission.path.n_points, 3);
    ck_assert_double_eq(set.cases[0].mission.path.points[2][1], 1.5);
    marv_sim_scenario_set_free(&set);
}
END_TEST

START_TEST(test_cases_file)
{
    marv_sim_scenario_set set;
    char err[512];
    const char *text =
        "{\"cases\":[\n"
        " {\"name\":\"a\",\"path\":{\"type\":\"circle\",\"r_m\":1},\"speed_mps\":-0.3,"
        "\"duration_s\":10,\"initial\":{\"x_m\":1,\"y_m\":0,\"heading_deg\":-90}},\n"
        " {\"name\":\"b\",\"path\":{\"type\":\"lemniscate\",\"a_m\":3},\"speed_mps\":0.3,"
        "\"duration_s\":20,\"initial\":{\"x_m\":3,\"y_m\":0,\"heading_deg\":90},"
        "\"method\":\"fixed\"}\n]}";
    ck_assert_int_eq(parse(text, &set, err, sizeof(err)), 0);
    ck_assert_uint_eq(set.count, 2);
    ck_assert_str_eq(set.cases[0].mission.name, "a");
    ck_assert_str_eq(set.cases[1].mission.name, "b");
    ck_assert_int_eq(set.cases[1].mission.method, MARV_MISSION_METHOD_FIXED);
    ck_assert_double_eq(set.cases[1].mission.path.a_m, 3.0);
    marv_sim_scenario_set_free(&set);
}
END_TEST

START_TEST(test_method_table)
{
    size_t n = 0, i;
    const marv_mission_method_info *t = marv_mission_method_table(&n);
    marv_sim_scenario_set set;
    char err[512];
    ck_assert_uint_ge(n, 4);
    for (i = 0; i < n; ++i) {
        ck_assert_ptr_eq(marv_mission_method_find(t[i].name), &t[i]);
        ck_assert_ptr_eq(marv_mission_method_info_get(t[i].id), &t[i]);
    }
    ck_assert_ptr_null(marv_mission_method_find("Paper"));
    /* the ablation rows: law BEST with exactly one part off each, every part once */
    {
        uint32_t seen = 0u;
        for (i = 0; i < n; ++i) {
            const uint32_t d = t[i].best_disabled;
            if (strncmp(t[i].name, "best_no_", 8) == 0) {
                ck_assert_int_eq(t[i].law, MARV_LAW_BEST);
                ck_assert_uint_ne(d, 0u);
                ck_assert_uint_eq(d & (d - 1u), 0u); /* one bit */
                ck_assert_uint_eq(seen & d, 0u);
                seen |= d;
            } else {
                ck_assert_uint_eq(d, 0u);
            }
        }
        ck_assert_uint_eq(seen, MARV_BEST_OFF_ALL);
        ck_assert_int_eq(marv_mission_method_find("best")->law, MARV_LAW_BEST);
    }
    ck_assert_int_eq(marv_mission_method_find("fixed")->adjusts_gains, 0);
    ck_assert_int_eq(marv_mission_method_find("paper")->adjusts_gains, 1);
    /* variants set their reading of eqs. 26-28 */
    ck_assert_int_eq(parse(with(",\"method\":\"paper_rad\""), &set, err, sizeof(err)), 0);
    ck_assert_int_eq(set.cases[0].mission.method, MARV_MISSION_METHOD_PAPER_RAD);
    ck_assert_int_eq(set.cases[0].mission.gains.gain_unit, MARV_GAINS_UNIT_RAD);
    marv_sim_scenario_set_free(&set);
    ck_assert_int_eq(parse(with(",\"method\":\"paper_compound\""), &set, err, sizeof(err)), 0);
    ck_assert_int_eq(set.cases[0].mission.gains.gain_update, MARV_GAINS_UPDATE_COMPOUND);
    ck_assert_int_eq(set.cases[0].mission.gains.gain_unit, MARV_GAINS_UNIT_DEG);
    marv_sim_scenario_set_free(&set);
    /* explicit gain_* overrides the default of "paper" */
    ck_assert_int_eq(parse(with(",\"gains\":{\"gain_unit\":\"rad\"}"), &set, err, sizeof(err)),
                     0);
    ck_assert_int_eq(set.cases[0].mission.gains.gain_unit, MARV_GAINS_UNIT_RAD);
    marv_sim_scenario_set_free(&set);
    /* ... but may not contradict what a variant pins */
    reject_exact(with(",\"method\":\"paper_rad\",\"gains\":{\"gain_unit\":\"deg\"}"),
                 MARV_SIM_SCENARIO_E_INVALID,
                 "scenario error: gains.gain_unit: method \"paper_rad\" requires \"rad\"");
    reject_exact(with(",\"method\":\"magic\""), MARV_SIM_SCENARIO_E_INVALID,
                 "scenario error: method: must be one of \"fixed\", \"paper\", \"paper_rad\", "
                 "\"paper_compound\", \"best\", or best_no_<part> of the ablation "
                 "(docs/best.md) (got \"magic\")");
    /* an ablation row is a method like the others */
    {
        marv_sim_scenario_set abl;
        marv_mission_params mp;
        char e[256];
        ck_assert_int_eq(parse(with(",\"method\":\"best_no_recovery\""), &abl, e, sizeof(e)), 0);
        ck_assert_int_eq(abl.cases[0].mission.method, MARV_MISSION_METHOD_BEST_NO_RECOVERY);
        ck_assert_int_eq(marv_mission_to_params(&abl.cases[0].mission, &mp), MARV_OK);
        ck_assert_int_eq(mp.gains.law, MARV_LAW_BEST);
        ck_assert_uint_eq(mp.gains.best_disabled, MARV_BEST_OFF_RECOVERY);
        marv_sim_scenario_set_free(&abl);
        ck_assert_int_eq(parse(with(",\"method\":\"best\""), &abl, e, sizeof(e)), 0);
        ck_assert_int_eq(marv_mission_to_params(&abl.cases[0].mission, &mp), MARV_OK);
        ck_assert_uint_eq(mp.gains.best_disabled, 0u);
        marv_sim_scenario_set_free(&abl);
    }
}
END_TEST

/* Canonical JSON: parse -> serialise -> parse -> serialise is a fixed point, and every
 * field survives (compared through a second serialisation of an independently built struct). */
START_TEST(test_canonical_round_trip)
{
    const char *texts[4];
    char t3[4096];
    size_t i;
    snprintf(t3, sizeof(t3), "%s",
             with(",\"vehicle\":{\"n_trailers\":1,\"L_m\":[0.123456789012345]},"
                  "\"limits\":{\"u_mps\":null,\"w_dps\":null},\"seed\":9007199254740992,"
                  "\"sensors\":\"encoders\",\"noise\":{\"hitch_counts_std\":0.1}"));
    texts[0] = ISSUE_EXAMPLE;
    texts[1] = "{\"name\":\"p\",\"path\":{\"type\":\"polyline\",\"points\":[[0,0],[1e-7,0.1],"
               "[-3.25,1]]},\"speed_mps\":0.1,\"duration_s\":1,\"initial\":{\"x_m\":0.1,"
               "\"y_m\":0.2,\"heading_deg\":0.3,\"gamma2_deg\":-0.0}}";
    texts[2] = "{\"name\":\"l\",\"path\":{\"type\":\"line\",\"x0_m\":1,\"y0_m\":2,"
               "\"heading_deg\":3},\"speed_mps\":0.1,\"duration_s\":1,\"initial\":{\"x_m\":0,"
               "\"y_m\":0,\"heading_deg\":0},\"method\":\"paper_compound\"}";
    texts[3] = t3;
    for (i = 0; i < 4; ++i) {
        marv_sim_scenario_set a, b;
        char err[512];
        char *ja, *jb;
        ck_assert_msg(parse(texts[i], &a, err, sizeof(err)) == 0, "%s", err);
        ja = marv_sim_scenario_to_json(&a.cases[0]);
        ck_assert_ptr_nonnull(ja);
        ck_assert_msg(parse(ja, &b, err, sizeof(err)) == 0, "%s: %s", ja, err);
        jb = marv_sim_scenario_to_json(&b.cases[0]);
        ck_assert_str_eq(ja, jb);
        ck_assert_double_eq(a.cases[0].mission.initial.x_m, b.cases[0].mission.initial.x_m);
        ck_assert_double_eq(a.cases[0].mission.vehicle.L[1], b.cases[0].mission.vehicle.L[1]);
        ck_assert_uint_eq(a.cases[0].seed, b.cases[0].seed);
        free(ja);
        free(jb);
        marv_sim_scenario_set_free(&a);
        marv_sim_scenario_set_free(&b);
    }
    /* The issue example, canonically (all defaults explicit, fixed order). */
    {
        marv_sim_scenario_set a;
        char err[512];
        char *j;
        ck_assert_int_eq(parse(ISSUE_EXAMPLE, &a, err, sizeof(err)), 0);
        j = marv_sim_scenario_to_json(&a.cases[0]);
        ck_assert_str_eq(
            j,
            "{\"name\":\"paper_a\",\"path\":{\"type\":\"lemniscate\",\"a_m\":2},"
            "\"speed_mps\":-0.35,\"duration_s\":90,\"initial\":{\"x_m\":2,\"y_m\":0,"
            "\"heading_deg\":-90,\"gamma1_deg\":0,\"gamma2_deg\":0},\"method\":\"paper\","
            "\"sensors\":\"ideal\",\"limits\":{\"u_mps\":0.75,\"w_dps\":100},\"seed\":1,"
            "\"vehicle\":{\"n_trailers\":2,\"L0_m\":0.3,\"L_m\":[0.455,0.455],\"Lh_m\":[0.28],"
            "\"b_m\":0.2,\"track_m\":0.33,\"wheel_radius_m\":0.0975,"
            "\"theta\":[0.23882,0.23938,0.0038418,0.9435,-0.007849,0.92249]},"
            "\"gains\":{\"K1\":0.8,\"K2\":0.8,\"ku\":4,\"kw\":4,\"lambda_K1\":0.015,"
            "\"lambda_ku\":0.2,\"lambda_kw\":0.1,\"gain_unit\":\"deg\",\"gain_sign\":\"abs\","
            "\"gain_update\":\"nominal\",\"gain_input\":\"kinematic\"},\"sim\":{\"rk4_dt_s\":0.001,\"control_dt_s\":0.1},"
            "\"saturation\":\"drive\",\"jackknife_deg\":90,\"noise\":{\"hitch_counts_std\":0},"
            "\"encoders\":{\"wheel_ticks_per_rev\":76600,\"hitch_counts_per_rev\":4096,"
            "\"hitch_offset_deg\":[0,0]}}");
        free(j);
        marv_sim_scenario_set_free(&a);
    }
}
END_TEST

START_TEST(test_describe)
{
    marv_sim_scenario_set set;
    char err[512], line[256];
    ck_assert_int_eq(parse(ISSUE_EXAMPLE, &set, err, sizeof(err)), 0);
    marv_sim_scenario_describe(&set.cases[0], line, sizeof(line));
    ck_assert_str_eq(line, "paper_a (lemniscate a=2.00 m, speed -0.35 m/s, 90.0 s, method paper)");
    marv_sim_scenario_set_free(&set);
}
END_TEST

/* Scenario -> plant: the initial configuration lands where the file says. */
START_TEST(test_to_plant)
{
    marv_sim_scenario_set set;
    char err[512];
    marv_sim_plant_params pp;
    marv_sim_sensor_params sp;
    marv_sim_plant pl;
    marv_sim_plant_output o;
    ck_assert_int_eq(parse(with(",\"limits\":{\"u_mps\":0.5,\"w_dps\":null},\"jackknife_deg\":60,"
                                "\"sensors\":\"encoders\",\"encoders\":{\"hitch_offset_deg\":"
                                "[90,0]}"),
                           &set, err, sizeof(err)),
                     0);
    ck_assert_int_eq(marv_sim_scenario_plant_params(&set.cases[0], &pp), 0);
    ck_assert_double_eq(pp.u_limit, 0.5);
    ck_assert_int_eq(pp.w_limit_enabled, 0);
    ck_assert_double_eq_tol(pp.jackknife_threshold, MARV_SIM_PI / 3.0, 1e-15);
    ck_assert_double_eq(pp.L[2], 0.455);
    ck_assert_int_eq(marv_sim_scenario_sensor_params(&set.cases[0], &sp), 0);
    ck_assert_int_eq(sp.mode, MARV_SIM_SENSORS_ENCODERS);
    ck_assert_double_eq_tol(sp.hitch_offset[1], MARV_SIM_PI / 2.0, 1e-15);
    ck_assert_int_eq(marv_sim_plant_init(&pl, &pp), 0);
    ck_assert_int_eq(marv_sim_scenario_apply_initial(&set.cases[0], &pl), 0);
    marv_sim_plant_get_output(&pl, &o);
    ck_assert_double_eq_tol(o.xc, 2.0, 1e-12);
    ck_assert_double_eq_tol(o.yc, 0.0, 1e-12);
    ck_assert_double_eq_tol(o.psi[2], -MARV_SIM_PI / 2.0, 1e-12);
    marv_sim_scenario_set_free(&set);
}
END_TEST

/* The keys added with the mission split: drive, limits.jackknife_deg, encoders.hitch_sign,
 * vehicle.model_theta; and what their absence means. */
START_TEST(test_mission_split_keys)
{
    marv_sim_scenario_set set;
    char err[512];
    const marv_sim_scenario *sc;
    marv_sim_sensor_params sp;
    /* absent: drive from the speed's sign, the supervisor's limit = 90, signs +1, eq. 13 */
    ck_assert_int_eq(parse(with(""), &set, err, sizeof(err)), 0);
    sc = &set.cases[0];
    ck_assert_int_eq(sc->mission.drive, MARV_DRIVE_AUTO);
    ck_assert_double_eq(sc->mission.limits.jackknife_deg, 90.0);
    ck_assert_int_eq(sc->mission.encoders.hitch_sign[1], 1);
    ck_assert_int_eq(sc->mission.encoders.hitch_sign[2], 1);
    ck_assert_double_eq(sc->mission.vehicle.model_theta[0], 0.23882);
    ck_assert_double_eq(sc->plant_theta[5], 0.92249);
    marv_sim_scenario_set_free(&set);
    /* the top-level jackknife_deg alone sets both (its meaning before the split) */
    ck_assert_int_eq(parse(with(",\"jackknife_deg\":80"), &set, err, sizeof(err)), 0);
    ck_assert_double_eq(set.cases[0].jackknife_deg, 80.0);
    ck_assert_double_eq(set.cases[0].mission.limits.jackknife_deg, 80.0);
    marv_sim_scenario_set_free(&set);
    /* limits.jackknife_deg sets the supervisor's only */
    ck_assert_int_eq(parse(with(",\"jackknife_deg\":80,\"limits\":{\"jackknife_deg\":60}"), &set,
                           err, sizeof(err)),
                     0);
    ck_assert_double_eq(set.cases[0].jackknife_deg, 80.0);
    ck_assert_double_eq(set.cases[0].mission.limits.jackknife_deg, 60.0);
    marv_sim_scenario_set_free(&set);
    ck_assert_int_eq(parse(with(",\"limits\":{\"jackknife_deg\":70}"), &set, err, sizeof(err)), 0);
    ck_assert_double_eq(set.cases[0].jackknife_deg, 90.0);
    ck_assert_double_eq(set.cases[0].mission.limits.jackknife_deg, 70.0);
    marv_sim_scenario_set_free(&set);
    /* drive, signs, the compensator's model; the true plant defaults to that model */
    ck_assert_int_eq(parse(with(",\"drive\":\"reverse\",\"encoders\":{\"hitch_sign\":[-1,1],"
                                "\"hitch_offset_deg\":[90,0]},\"sensors\":\"encoders\","
                                "\"vehicle\":{\"model_theta\":[1,2,3,4,5,6]}"),
                           &set, err, sizeof(err)),
                     0);
    sc = &set.cases[0];
    ck_assert_int_eq(sc->mission.drive, MARV_DRIVE_REVERSE);
    ck_assert_int_eq(sc->mission.encoders.hitch_sign[1], -1);
    ck_assert_int_eq(sc->mission.encoders.hitch_sign[2], 1);
    ck_assert_double_eq(sc->mission.vehicle.model_theta[3], 4.0);
    ck_assert_double_eq(sc->plant_theta[3], 4.0);
    /* the sensor model gets the same calibration facts */
    ck_assert_int_eq(marv_sim_scenario_sensor_params(sc, &sp), 0);
    ck_assert_int_eq(sp.hitch_sign[1], -1);
    ck_assert_int_eq(sp.hitch_sign[2], 1);
    ck_assert_double_eq_tol(sp.hitch_offset[1], MARV_SIM_PI / 2.0, 1e-15);
    marv_sim_scenario_set_free(&set);
    /* a mismatch: the plant's own theta next to the model */
    ck_assert_int_eq(parse(with(",\"vehicle\":{\"theta\":[2,2,0,1,0,1],\"model_theta\":"
                                "[1,1,0,1,0,1]},\"drive\":\"forward\""),
                           &set, err, sizeof(err)),
                     0);
    ck_assert_double_eq(set.cases[0].plant_theta[0], 2.0);
    ck_assert_double_eq(set.cases[0].mission.vehicle.model_theta[0], 1.0);
    ck_assert_int_eq(set.cases[0].mission.drive, MARV_DRIVE_FORWARD);
    marv_sim_scenario_set_free(&set);
    /* rejections name the new keys */
    reject_exact(with(",\"drive\":\"backwards\""), MARV_SIM_SCENARIO_E_INVALID,
                 "scenario error: drive: must be one of \"reverse\", \"forward\" (got "
                 "\"backwards\")");
    reject_path(with(",\"drive\":-1"), "drive");
    reject_path(with(",\"limits\":{\"jackknife_deg\":0}"), "limits.jackknife_deg");
    reject_path(with(",\"limits\":{\"jackknife_deg\":190}"), "limits.jackknife_deg");
    reject_path(with(",\"limits\":{\"jackknife_deg\":null}"), "limits.jackknife_deg");
    reject_exact(with(",\"encoders\":{\"hitch_sign\":[1,0.5]}"), MARV_SIM_SCENARIO_E_INVALID,
                 "scenario error: encoders.hitch_sign[1]: must be 1 or -1 (got 0.5)");
    reject_path(with(",\"encoders\":{\"hitch_sign\":[1]}"), "encoders.hitch_sign");
    reject_path(with(",\"vehicle\":{\"model_theta\":[1,0,1,1,1,1]}"), "vehicle.model_theta[1]");
    reject_path(with(",\"vehicle\":{\"model_theta\":[1,1]}"), "vehicle.model_theta");
    /* initial gammas within the supervisor's guard and within the plant's threshold */
    reject_path("{\"name\":\"t\",\"path\":{\"type\":\"circle\",\"r_m\":2},\"speed_mps\":-0.3,"
                "\"duration_s\":10,\"initial\":{\"x_m\":2,\"y_m\":0,\"heading_deg\":-90,"
                "\"gamma1_deg\":35},\"limits\":{\"jackknife_deg\":30}}",
                "initial.gamma1_deg");
    {
        marv_sim_scenario_set bad;
        const char *t = "{\"name\":\"t\",\"path\":{\"type\":\"circle\",\"r_m\":2},"
                        "\"speed_mps\":-0.3,\"duration_s\":10,\"initial\":{\"x_m\":2,\"y_m\":0,"
                        "\"heading_deg\":-90,\"gamma1_deg\":35},\"jackknife_deg\":30,"
                        "\"limits\":{\"jackknife_deg\":60}}";
        ck_assert_int_eq(parse(t, &bad, err, sizeof(err)), MARV_SIM_SCENARIO_E_INVALID);
        ck_assert_str_eq(err, "scenario error: initial.gamma1_deg: must be within +-jackknife_deg "
                              "(30; the chain would start jackknifed)");
    }
}
END_TEST

/* The new keys survive the canonical JSON; old files keep their canonical text. */
START_TEST(test_canonical_new_keys)
{
    marv_sim_scenario_set a, b;
    char err[512];
    char *ja, *jb;
    const char *text =
        "{\"name\":\"n\",\"path\":{\"type\":\"polyline\",\"points\":[[0,0],[3,0]]},"
        "\"speed_mps\":0.35,\"drive\":\"reverse\",\"duration_s\":10,\"initial\":{\"x_m\":0,"
        "\"y_m\":0,\"heading_deg\":180},\"jackknife_deg\":85,\"limits\":{\"jackknife_deg\":60},"
        "\"vehicle\":{\"model_theta\":[1,2,3,4,5,6]},\"encoders\":{\"hitch_sign\":[1,-1]}}";
    ck_assert_msg(parse(text, &a, err, sizeof(err)) == 0, "%s", err);
    ja = marv_sim_scenario_to_json(&a.cases[0]);
    ck_assert_ptr_nonnull(ja);
    ck_assert_ptr_nonnull(strstr(ja, ",\"drive\":\"reverse\","));
    ck_assert_ptr_nonnull(strstr(ja, "\"limits\":{\"u_mps\":0.75,\"w_dps\":100,"
                                     "\"jackknife_deg\":60}"));
    ck_assert_ptr_nonnull(strstr(ja, "\"theta\":[1,2,3,4,5,6],\"model_theta\":[1,2,3,4,5,6]"));
    ck_assert_ptr_nonnull(strstr(ja, "\"hitch_sign\":[1,-1]"));
    ck_assert_ptr_nonnull(strstr(ja, "\"jackknife_deg\":85"));
    ck_assert_msg(parse(ja, &b, err, sizeof(err)) == 0, "%s: %s", ja, err);
    jb = marv_sim_scenario_to_json(&b.cases[0]);
    ck_assert_str_eq(ja, jb);
    ck_assert(memcmp(&a.cases[0], &b.cases[0], sizeof(a.cases[0])) == 0);
    free(ja);
    free(jb);
    marv_sim_scenario_set_free(&a);
    marv_sim_scenario_set_free(&b);
    /* limits.jackknife_deg equal to the plant's: not written, and read back the same */
    ck_assert_int_eq(parse(with(",\"jackknife_deg\":70,\"limits\":{\"jackknife_deg\":70}"), &a,
                           err, sizeof(err)),
                     0);
    ja = marv_sim_scenario_to_json(&a.cases[0]);
    ck_assert_ptr_null(strstr(ja, "\"w_dps\":100,\"jackknife_deg\""));
    ck_assert_int_eq(parse(ja, &b, err, sizeof(err)), 0);
    ck_assert_double_eq(b.cases[0].mission.limits.jackknife_deg, 70.0);
    free(ja);
    marv_sim_scenario_set_free(&a);
    marv_sim_scenario_set_free(&b);
}
END_TEST

/* ---- rejections: one test per kind ---- */

START_TEST(test_reject_unknown_key)
{
    reject_exact(with(",\"colour\":\"red\""), MARV_SIM_SCENARIO_E_INVALID,
                 "scenario error: colour: unknown key (expected one of: name, path, speed_mps, "
                 "drive, duration_s, initial, method, sensors, limits, seed, vehicle, gains, sim, "
                 "saturation, jackknife_deg, noise, encoders, faults)");
    reject_path(with(",\"limits\":{\"u_mps\":1,\"v_mps\":1}"), "limits.v_mps");
    reject_path(with(",\"vehicle\":{\"mass_kg\":3}"), "vehicle.mass_kg");
    reject_path(with(",\"gains\":{\"K3\":1}"), "gains.K3");
    reject_path(with(",\"sim\":{\"dt\":1}"), "sim.dt");
    reject_path(with(",\"noise\":{\"wheel\":1}"), "noise.wheel");
    reject_path(with(",\"encoders\":{\"bits\":12}"), "encoders.bits");
    reject_path("{\"name\":\"t\",\"path\":{\"type\":\"circle\",\"r_m\":2,\"a_m\":1},"
                "\"speed_mps\":-0.3,\"duration_s\":10,\"initial\":{\"x_m\":2,\"y_m\":0,"
                "\"heading_deg\":-90}}",
                "path.a_m");
    reject_path("{\"name\":\"t\",\"path\":{\"type\":\"circle\",\"r_m\":2},\"speed_mps\":-0.3,"
                "\"duration_s\":10,\"initial\":{\"x_m\":2,\"y_m\":0,\"heading_deg\":-90,"
                "\"psi_deg\":0}}",
                "initial.psi_deg");
    reject_path("{\"cases\":[{\"name\":\"a\",\"path\":{\"type\":\"circle\",\"r_m\":1},"
                "\"speed_mps\":-0.3,\"duration_s\":10,\"initial\":{\"x_m\":1,\"y_m\":0,"
                "\"heading_deg\":-90},\"Method\":\"fixed\"}]}",
                "cases[0].Method");
    reject_path("{\"cases\":[],\"name\":\"x\"}", "name");
}
END_TEST

START_TEST(test_reject_wrong_type)
{
    reject_exact(with(",\"seed\":\"1\""), MARV_SIM_SCENARIO_E_INVALID,
                 "scenario error: seed: must be an integer (got string)");
    reject_exact(with(",\"seed\":2.5"), MARV_SIM_SCENARIO_E_INVALID,
                 "scenario error: seed: must be an integer in 0..9007199254740992 (got 2.5)");
    reject_exact(with(",\"limits\":{\"w_dps\":[100]}"), MARV_SIM_SCENARIO_E_INVALID,
                 "scenario error: limits.w_dps: must be a number or null (got array)");
}
END_TEST

START_TEST(test_reject_wrong_types)
{
    reject_exact("{\"name\":\"t\",\"path\":{\"type\":\"circle\",\"r_m\":2},\"speed_mps\":\"fast\","
                 "\"duration_s\":10,\"initial\":{\"x_m\":2,\"y_m\":0,\"heading_deg\":-90}}",
                 MARV_SIM_SCENARIO_E_INVALID,
                 "scenario error: speed_mps: must be a number (got string)");
    reject_path("{\"name\":7,\"path\":{\"type\":\"circle\",\"r_m\":2},\"speed_mps\":-0.3,"
                "\"duration_s\":10,\"initial\":{\"x_m\":2,\"y_m\":0,\"heading_deg\":-90}}",
                "name");
    reject_path("{\"name\":\"t\",\"path\":[],\"speed_mps\":-0.3,\"duration_s\":10,"
                "\"initial\":{\"x_m\":2,\"y_m\":0,\"heading_deg\":-90}}",
                "path");
    reject_path("{\"name\":\"t\",\"path\":{\"type\":\"circle\",\"r_m\":true},\"speed_mps\":-0.3,"
                "\"duration_s\":10,\"initial\":{\"x_m\":2,\"y_m\":0,\"heading_deg\":-90}}",
                "path.r_m");
    reject_path(with(",\"limits\":{\"u_mps\":\"none\"}"), "limits.u_mps");
    reject_path(with(",\"method\":1"), "method");
    reject_path(with(",\"sensors\":\"lidar\""), "sensors");
    reject_path(with(",\"seed\":1.5"), "seed");
    reject_path(with(",\"seed\":-1"), "seed");
    reject_path(with(",\"vehicle\":{\"n_trailers\":2.5}"), "vehicle.n_trailers");
    reject_path(with(",\"vehicle\":{\"theta\":[1,2,3,4,5,\"6\"]}"), "vehicle.theta[5]");
    reject_path(with(",\"vehicle\":{\"L_m\":0.4}"), "vehicle.L_m");
    reject_path(with(",\"gains\":{\"gain_unit\":\"grad\"}"), "gains.gain_unit");
    reject_path(with(",\"saturation\":true"), "saturation");
    reject_path(with(",\"noise\":3"), "noise");
    reject_path("{\"name\":\"t\",\"path\":{\"type\":\"polyline\",\"points\":[[0,0],[1,\"a\"]]},"
                "\"speed_mps\":-0.3,\"duration_s\":10,\"initial\":{\"x_m\":2,\"y_m\":0,"
                "\"heading_deg\":-90}}",
                "path.points[1][1]");
    reject_path("{\"name\":\"t\",\"path\":{\"type\":\"polyline\",\"points\":[[0,0],[1,2,3]]},"
                "\"speed_mps\":-0.3,\"duration_s\":10,\"initial\":{\"x_m\":2,\"y_m\":0,"
                "\"heading_deg\":-90}}",
                "path.points[1]");
    reject_path("{\"cases\":{}}", "cases");
    reject_path("[1,2]", "(top level)");
}
END_TEST

START_TEST(test_reject_missing_key)
{
    reject_exact("{\"name\":\"t\",\"path\":{\"type\":\"lemniscate\"},\"speed_mps\":-0.3,"
                 "\"duration_s\":10,\"initial\":{\"x_m\":2,\"y_m\":0,\"heading_deg\":-90}}",
                 MARV_SIM_SCENARIO_E_INVALID,
                 "scenario error: path.a_m: missing required key");
    reject_path("{\"path\":{\"type\":\"circle\",\"r_m\":2},\"speed_mps\":-0.3,\"duration_s\":10,"
                "\"initial\":{\"x_m\":2,\"y_m\":0,\"heading_deg\":-90}}",
                "name");
    reject_path("{\"name\":\"t\",\"speed_mps\":-0.3,\"duration_s\":10,"
                "\"initial\":{\"x_m\":2,\"y_m\":0,\"heading_deg\":-90}}",
                "path");
    reject_path("{\"name\":\"t\",\"path\":{\"type\":\"circle\",\"r_m\":2},\"duration_s\":10,"
                "\"initial\":{\"x_m\":2,\"y_m\":0,\"heading_deg\":-90}}",
                "speed_mps");
    reject_path("{\"name\":\"t\",\"path\":{\"type\":\"circle\",\"r_m\":2},\"speed_mps\":-0.3,"
                "\"initial\":{\"x_m\":2,\"y_m\":0,\"heading_deg\":-90}}",
                "duration_s");
    reject_path("{\"name\":\"t\",\"path\":{\"type\":\"circle\",\"r_m\":2},\"speed_mps\":-0.3,"
                "\"duration_s\":10}",
                "initial");
    reject_path("{\"name\":\"t\",\"path\":{\"type\":\"circle\",\"r_m\":2},\"speed_mps\":-0.3,"
                "\"duration_s\":10,\"initial\":{\"x_m\":2,\"heading_deg\":-90}}",
                "initial.y_m");
    reject_path("{\"name\":\"t\",\"path\":{\"r_m\":2},\"speed_mps\":-0.3,\"duration_s\":10,"
                "\"initial\":{\"x_m\":2,\"y_m\":0,\"heading_deg\":-90}}",
                "path.type");
    reject_path("{\"name\":\"t\",\"path\":{\"type\":\"line\",\"x0_m\":0,\"y0_m\":0},"
                "\"speed_mps\":-0.3,\"duration_s\":10,\"initial\":{\"x_m\":2,\"y_m\":0,"
                "\"heading_deg\":-90}}",
                "path.heading_deg");
    reject_path("{\"cases\":[{\"name\":\"a\",\"path\":{\"type\":\"circle\",\"r_m\":1},"
                "\"speed_mps\":-0.3,\"duration_s\":10,\"initial\":{\"x_m\":1,\"y_m\":0,"
                "\"heading_deg\":-90}},{\"name\":\"b\",\"speed_mps\":-0.3,\"duration_s\":10,"
                "\"initial\":{\"x_m\":1,\"y_m\":0,\"heading_deg\":-90}}]}",
                "cases[1].path");
}
END_TEST

START_TEST(test_reject_impossible_values)
{
    char text[4096];
    int i;
    reject_exact("{\"cases\":[{\"name\":\"a\",\"path\":{\"type\":\"circle\",\"r_m\":1},"
                 "\"speed_mps\":-0.3,\"duration_s\":10,\"initial\":{\"x_m\":1,\"y_m\":0,"
                 "\"heading_deg\":-90}},{\"name\":\"b\",\"path\":{\"type\":\"circle\",\"r_m\":1},"
                 "\"speed_mps\":-0.3,\"duration_s\":10,\"initial\":{\"x_m\":1,\"y_m\":0,"
                 "\"heading_deg\":-90}},{\"name\":\"c\",\"path\":{\"type\":\"lemniscate\","
                 "\"a_m\":0},\"speed_mps\":-0.3,\"duration_s\":10,\"initial\":{\"x_m\":1,"
                 "\"y_m\":0,\"heading_deg\":-90}}]}",
                 MARV_SIM_SCENARIO_E_INVALID, "scenario error: cases[2].path.a_m: must be > 0");
    reject_path("{\"name\":\"t\",\"path\":{\"type\":\"circle\",\"r_m\":-1},\"speed_mps\":-0.3,"
                "\"duration_s\":10,\"initial\":{\"x_m\":2,\"y_m\":0,\"heading_deg\":-90}}",
                "path.r_m");
    reject_path("{\"name\":\"t\",\"path\":{\"type\":\"circle\",\"r_m\":2},\"speed_mps\":-2.5,"
                "\"duration_s\":10,\"initial\":{\"x_m\":2,\"y_m\":0,\"heading_deg\":-90}}",
                "speed_mps");
    reject_path("{\"name\":\"t\",\"path\":{\"type\":\"circle\",\"r_m\":2},\"speed_mps\":-0.3,"
                "\"duration_s\":0,\"initial\":{\"x_m\":2,\"y_m\":0,\"heading_deg\":-90}}",
                "duration_s");
    reject_path("{\"name\":\"t\",\"path\":{\"type\":\"circle\",\"r_m\":2},\"speed_mps\":-0.3,"
                "\"duration_s\":-5,\"initial\":{\"x_m\":2,\"y_m\":0,\"heading_deg\":-90}}",
                "duration_s");
    reject_path("{\"name\":\"t\",\"path\":{\"type\":\"polyline\",\"points\":[[0,0]]},"
                "\"speed_mps\":-0.3,\"duration_s\":10,\"initial\":{\"x_m\":2,\"y_m\":0,"
                "\"heading_deg\":-90}}",
                "path.points");
    /* 33 points */
    {
        size_t len = (size_t)snprintf(text, sizeof(text),
                                      "{\"name\":\"t\",\"path\":{\"type\":\"polyline\",\"points\":[");
        for (i = 0; i < 33; ++i) {
            len += (size_t)snprintf(text + len, sizeof(text) - len, "%s[%d,0]", i ? "," : "", i);
        }
        snprintf(text + len, sizeof(text) - len,
                 "]},\"speed_mps\":-0.3,\"duration_s\":10,\"initial\":{\"x_m\":2,\"y_m\":0,"
                 "\"heading_deg\":-90}}");
        reject_path(text, "path.points");
    }
    reject_path("{\"name\":\"t\",\"path\":{\"type\":\"polyline\",\"points\":[[0,0],[1,1],[1,1]]},"
                "\"speed_mps\":-0.3,\"duration_s\":10,\"initial\":{\"x_m\":2,\"y_m\":0,"
                "\"heading_deg\":-90}}",
                "path.points[2]");
    reject_path(with(",\"vehicle\":{\"n_trailers\":0}"), "vehicle.n_trailers");
    reject_path(with(",\"vehicle\":{\"n_trailers\":5}"), "vehicle.n_trailers");
    reject_exact(
        "{\"name\":\"t\",\"path\":{\"type\":\"circle\",\"r_m\":2},\"speed_mps\":-0.3,"
        "\"duration_s\":10,\"initial\":{\"x_m\":2,\"y_m\":0,\"heading_deg\":-90,\"gamma3_deg\":0}}",
        MARV_SIM_SCENARIO_E_INVALID,
        "scenario error: initial.gamma3_deg: hitch 3 does not exist (vehicle.n_trailers = 2)");
    reject_path("{\"name\":\"t\",\"path\":{\"type\":\"circle\",\"r_m\":2},\"speed_mps\":-0.3,"
                "\"duration_s\":10,\"initial\":{\"x_m\":2,\"y_m\":0,\"heading_deg\":-90,"
                "\"gamma2_deg\":0},\"vehicle\":{\"n_trailers\":1}}",
                "initial.gamma2_deg");
    reject_path("{\"name\":\"t\",\"path\":{\"type\":\"circle\",\"r_m\":2},\"speed_mps\":-0.3,"
                "\"duration_s\":10,\"initial\":{\"x_m\":2,\"y_m\":0,\"heading_deg\":-90,"
                "\"gamma1_deg\":95}}",
                "initial.gamma1_deg");
    reject_path(with(",\"vehicle\":{\"L_m\":[0.4]}"), "vehicle.L_m");
    reject_path(with(",\"vehicle\":{\"L_m\":[0.4,0]}"), "vehicle.L_m[1]");
    reject_path(with(",\"vehicle\":{\"Lh_m\":[0.1,0.2]}"), "vehicle.Lh_m");
    reject_path(with(",\"vehicle\":{\"Lh_m\":[-0.1]}"), "vehicle.Lh_m[0]");
    reject_path(with(",\"vehicle\":{\"L0_m\":-0.3}"), "vehicle.L0_m");
    reject_path(with(",\"vehicle\":{\"theta\":[0,1,1,1,1,1]}"), "vehicle.theta[0]");
    reject_path(with(",\"vehicle\":{\"theta\":[1,1,1]}"), "vehicle.theta");
    reject_path(with(",\"vehicle\":{\"track_m\":0}"), "vehicle.track_m");
    reject_path(with(",\"limits\":{\"u_mps\":0}"), "limits.u_mps");
    reject_path(with(",\"limits\":{\"w_dps\":-10}"), "limits.w_dps");
    reject_path(with(",\"gains\":{\"K1\":0}"), "gains.K1");
    reject_path(with(",\"gains\":{\"lambda_ku\":-0.1}"), "gains.lambda_ku");
    reject_path(with(",\"sim\":{\"rk4_dt_s\":0}"), "sim.rk4_dt_s");
    reject_path(with(",\"sim\":{\"control_dt_s\":0.1005}"), "sim.control_dt_s");
    reject_path(with(",\"sim\":{\"rk4_dt_s\":0.01,\"control_dt_s\":0.005}"), "sim.control_dt_s");
    reject_path(with(",\"jackknife_deg\":0"), "jackknife_deg");
    reject_path(with(",\"jackknife_deg\":181"), "jackknife_deg");
    reject_path(with(",\"noise\":{\"hitch_counts_std\":-1}"), "noise.hitch_counts_std");
    reject_path(with(",\"noise\":{\"hitch_counts_std\":1}"), "noise.hitch_counts_std");
    reject_path(with(",\"encoders\":{\"hitch_counts_per_rev\":1}"),
                "encoders.hitch_counts_per_rev");
    reject_path(with(",\"encoders\":{\"wheel_ticks_per_rev\":0}"),
                "encoders.wheel_ticks_per_rev");
    reject_path(with(",\"encoders\":{\"hitch_offset_deg\":[1]}"), "encoders.hitch_offset_deg");
    reject_path("{\"name\":\"a b\",\"path\":{\"type\":\"circle\",\"r_m\":2},\"speed_mps\":-0.3,"
                "\"duration_s\":10,\"initial\":{\"x_m\":2,\"y_m\":0,\"heading_deg\":-90}}",
                "name");
    reject_path("{\"name\":\"\",\"path\":{\"type\":\"circle\",\"r_m\":2},\"speed_mps\":-0.3,"
                "\"duration_s\":10,\"initial\":{\"x_m\":2,\"y_m\":0,\"heading_deg\":-90}}",
                "name");
    reject_path("{\"cases\":[]}", "cases");
    reject_exact("{\"cases\":[{\"name\":\"a\",\"path\":{\"type\":\"circle\",\"r_m\":1},"
                 "\"speed_mps\":-0.3,\"duration_s\":10,\"initial\":{\"x_m\":1,\"y_m\":0,"
                 "\"heading_deg\":-90}},{\"name\":\"a\",\"path\":{\"type\":\"circle\",\"r_m\":1},"
                 "\"speed_mps\":-0.3,\"duration_s\":10,\"initial\":{\"x_m\":1,\"y_m\":0,"
                 "\"heading_deg\":-90}}]}",
                 MARV_SIM_SCENARIO_E_INVALID,
                 "scenario error: cases[1].name: duplicate of cases[0].name (\"a\")");
}
END_TEST

/* NaN cannot be written in JSON; the struct validator catches it for programmatic edits
 * (e.g. a sweep overriding the speed). */
START_TEST(test_validate_struct)
{
    marv_sim_scenario_set set;
    char err[512];
    ck_assert_int_eq(parse(with(""), &set, err, sizeof(err)), 0);
    ck_assert_int_eq(marv_sim_scenario_validate(&set.cases[0], NULL, err, sizeof(err)), 0);
    set.cases[0].mission.speed_mps = NAN;
    ck_assert_int_eq(marv_sim_scenario_validate(&set.cases[0], "cases[4]", err, sizeof(err)),
                     MARV_SIM_SCENARIO_E_INVALID);
    ck_assert_str_eq(err, "scenario error: cases[4].speed_mps: must be within +-2.0 m/s");
    set.cases[0].mission.speed_mps = 0.3;
    set.cases[0].mission.path.r_m = NAN;
    ck_assert_int_eq(marv_sim_scenario_validate(&set.cases[0], "", err, sizeof(err)),
                     MARV_SIM_SCENARIO_E_INVALID);
    ck_assert_str_eq(err, "scenario error: path.r_m: must be > 0");
    marv_sim_scenario_set_free(&set);
}
END_TEST

START_TEST(test_reject_syntax_with_position)
{
    reject_exact("{\n  \"name\": \"t\",\n  \"speed_mps\": -0.35,,\n}", MARV_SIM_SCENARIO_E_SYNTAX,
                 "scenario error: 3:22: unexpected ',', expected a string key");
    reject_exact("{\"name\":\"a\",\"name\":\"b\"}", MARV_SIM_SCENARIO_E_SYNTAX,
                 "scenario error: 1:13: duplicate key \"name\"");
    {
        marv_sim_scenario_set set;
        char err[512];
        const char *t = "{\"a\":NaN}";
        ck_assert_int_eq(marv_sim_scenario_parse(t, strlen(t), "x.json", &set, err, sizeof(err)),
                         MARV_SIM_SCENARIO_E_SYNTAX);
        ck_assert_str_eq(err, "scenario error: x.json:1:6: unexpected 'N', expected a JSON value");
    }
}
END_TEST

START_TEST(test_load_file)
{
    char path[512], err[512];
    marv_sim_scenario_set set;
    FILE *f;
    snprintf(path, sizeof(path), "%s/test_scenario_load.json", MARV_SIM_TEST_TMPDIR);
    f = fopen(path, "wb");
    ck_assert_ptr_nonnull(f);
    fputs(ISSUE_EXAMPLE, f);
    fclose(f);
    ck_assert_int_eq(marv_sim_scenario_load_file(path, &set, err, sizeof(err)), 0);
    ck_assert_str_eq(set.cases[0].mission.name, "paper_a");
    marv_sim_scenario_set_free(&set);
    ck_assert_int_eq(marv_sim_scenario_load_file("/nonexistent/dir/x.json", &set, err,
                                                 sizeof(err)),
                     MARV_SIM_SCENARIO_E_IO);
    ck_assert_str_eq(err,
                     "scenario error: /nonexistent/dir/x.json: cannot open: No such file or "
                     "directory");
    remove(path);
}
END_TEST

static Suite *suite(void)
{
    Suite *s = suite_create("sim_scenario");
    TCase *ok = tcase_create("accept");
    TCase *bad = tcase_create("reject");
    tcase_add_test(ok, test_issue_example);
    tcase_add_test(ok, test_defaults_of_optional_keys);
    tcase_add_test(ok, test_all_optional_keys);
    tcase_add_test(ok, test_path_types);
    tcase_add_test(ok, test_cases_file);
    tcase_add_test(ok, test_method_table);
    tcase_add_test(ok, test_canonical_round_trip);
    tcase_add_test(ok, test_describe);
    tcase_add_test(ok, test_to_plant);
    tcase_add_test(ok, test_load_file);
    tcase_add_test(ok, test_mission_split_keys);
    tcase_add_test(ok, test_canonical_new_keys);
    tcase_add_test(bad, test_reject_unknown_key);
    tcase_add_test(bad, test_reject_wrong_type);
    tcase_add_test(bad, test_reject_wrong_types);
    tcase_add_test(bad, test_reject_missing_key);
    tcase_add_test(bad, test_reject_impossible_values);
    tcase_add_test(bad, test_validate_struct);
    tcase_add_test(bad, test_reject_syntax_with_position);
    suite_add_tcase(s, ok);
    suite_add_tcase(s, bad);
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
