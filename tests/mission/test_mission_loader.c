/* The robot-side mission loader: mission and scenario files (the simulator-only keys skipped,
 * unknown keys rejected by name), case selection, the conversion to the core's params (units
 * converted by hand here), the method override, the mission's canonical JSON, the core's own
 * checks; the loader's memory (the caller's arena: a 1000-case file within the documented
 * size, clean errors when too small, at every size). */
#include <check.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "marv_mission/mission.h"

#define PI 3.14159265358979323846

/* The loader's memory in these tests: as the robot's programs give it (MARV_MISSION_ARENA_BYTES),
 * emptied for each use. */
static marv_arena *fresh_arena(void)
{
    static unsigned char mem[MARV_MISSION_ARENA_BYTES];
    static marv_arena arena;
    marv_arena_init(&arena, mem, sizeof(mem));
    return &arena;
}

static const char *MINIMAL =
    "{\"name\":\"m\",\"path\":{\"type\":\"circle\",\"r_m\":2},\"speed_mps\":-0.3,"
    "\"duration_s\":10,\"initial\":{\"x_m\":2,\"y_m\":0,\"heading_deg\":-90}%s}";

static char *with(const char *extra)
{
    static char buf[4096];
    snprintf(buf, sizeof(buf), MINIMAL, extra);
    return buf;
}

static void write_file(const char *name, const char *text, char *path, size_t n)
{
    FILE *f;
    snprintf(path, n, "%s/%s", MARV_TEST_TMPDIR, name);
    f = fopen(path, "wb");
    ck_assert_ptr_nonnull(f);
    fputs(text, f);
    fclose(f);
}

static int parse1(const char *text, marv_mission *m, char *err, size_t n)
{
    marv_mission_set set;
    int rc = marv_mission_parse(text, strlen(text), NULL, fresh_arena(), &set, err, n);
    if (rc == 0) {
        ck_assert_uint_ge(set.count, 1);
        *m = set.cases[0];
    } else {
        ck_assert_ptr_null(set.cases);
    }
    return rc;
}

/* Rejected with a message that starts "scenario error: <path>: ". */
static void reject_path(const char *text, const char *path)
{
    marv_mission m;
    char err[512], want[256];
    int rc = parse1(text, &m, err, sizeof(err));
    snprintf(want, sizeof(want), "scenario error: %s: ", path);
    ck_assert_msg(rc == MARV_MISSION_E_INVALID, "accepted (rc %d): %s", rc, text);
    ck_assert_msg(strncmp(err, want, strlen(want)) == 0, "message '%s' does not start '%s'", err,
                  want);
}

START_TEST(test_loads_a_scenario_file)
{
    marv_mission m;
    char path[1024], err[512];
    snprintf(path, sizeof(path), "%s/scenarios/paper_a_perp.json", MARV_SOURCE_DIR);
    ck_assert_msg(marv_mission_load_file(path, NULL, fresh_arena(), &m, err, sizeof(err)) == 0, "%s", err);
    ck_assert_str_eq(m.name, "paper_a_perp");
    ck_assert_int_eq(m.path.type, MARV_PATH_LEMNISCATE);
    ck_assert_double_eq(m.path.a_m, 2.0);
    ck_assert_double_eq(m.speed_mps, -0.35);
    ck_assert_int_eq(m.drive, MARV_DRIVE_AUTO);
    ck_assert_double_eq(m.initial.x_m, 2.0);
    ck_assert_double_eq(m.initial.heading_deg, 180.0);
    ck_assert_int_eq(m.method, MARV_MISSION_METHOD_PAPER);
    ck_assert_int_eq(m.saturation, MARV_SAT_OFF);
    ck_assert_double_eq(m.limits.jackknife_deg, 90.0);
    ck_assert_double_eq(m.control_dt_s, 0.1);
    ck_assert_int_eq(m.vehicle.n_trailers, 2);
}
END_TEST

START_TEST(test_simulator_keys_are_skipped)
{
    marv_mission m;
    char err[512];
    /* every simulator-only key, with values the robot has no use for */
    ck_assert_msg(parse1(with(",\"sensors\":\"encoders\",\"seed\":7,\"noise\":"
                              "{\"hitch_counts_std\":1.5},\"sim\":{\"rk4_dt_s\":0.0005,"
                              "\"control_dt_s\":0.05},\"vehicle\":{\"theta\":[9,9,9,9,9,9]},"
                              "\"jackknife_deg\":75"),
                         &m, err, sizeof(err)) == 0,
                  "%s", err);
    ck_assert_double_eq(m.control_dt_s, 0.05);
    /* the compensator keeps its model: the plant's theta is not the mission's */
    ck_assert_double_eq(m.vehicle.model_theta[0], 0.23882);
    /* the plant's threshold is the default of the supervisor's guard */
    ck_assert_double_eq(m.limits.jackknife_deg, 75.0);
    /* a simulator-only key's value is not the loader's business */
    ck_assert_int_eq(parse1(with(",\"sensors\":\"lidar\",\"seed\":-3"), &m, err, sizeof(err)), 0);
    /* ... but unknown keys are rejected, wherever they are */
    reject_path(with(",\"colour\":\"red\""), "colour");
    reject_path(with(",\"vehicle\":{\"mass_kg\":3}"), "vehicle.mass_kg");
    reject_path(with(",\"noise\":{\"wheel\":1}"), "noise.wheel");
    reject_path(with(",\"noise\":2"), "noise");
    reject_path(with(",\"sim\":{\"dt\":1}"), "sim.dt");
    reject_path(with(",\"limits\":{\"v_mps\":1}"), "limits.v_mps");
    reject_path(with(",\"encoders\":{\"bits\":12}"), "encoders.bits");
    /* the inherited guard must be valid, named after the key it came from */
    reject_path(with(",\"jackknife_deg\":0"), "jackknife_deg");
    reject_path(with(",\"limits\":{\"jackknife_deg\":181}"), "limits.jackknife_deg");
}
END_TEST

START_TEST(test_mission_checks)
{
    marv_mission m;
    char err[512];
    reject_path(with(",\"drive\":\"sideways\""), "drive");
    reject_path(with(",\"sim\":{\"control_dt_s\":0.0005}"), "sim.control_dt_s");
    reject_path(with(",\"sim\":{\"control_dt_s\":0.1005}"), "sim.control_dt_s");
    reject_path(with(",\"sim\":{\"control_dt_s\":11}"), "sim.control_dt_s");
    reject_path(with(",\"encoders\":{\"hitch_sign\":[1,2]}"), "encoders.hitch_sign[1]");
    reject_path("{\"name\":\"m\",\"path\":{\"type\":\"circle\",\"r_m\":-2},\"speed_mps\":-0.3,"
                "\"duration_s\":10,\"initial\":{\"x_m\":2,\"y_m\":0,\"heading_deg\":-90}}",
                "path.r_m");
    reject_path(with(",\"gains\":{\"K1\":0}"), "gains.K1");
    reject_path(with(",\"method\":\"paper_rad\",\"gains\":{\"gain_unit\":\"deg\"}"),
                "gains.gain_unit");
    /* a whole number of milliseconds, any: 5 ms */
    ck_assert_int_eq(parse1(with(",\"sim\":{\"control_dt_s\":0.005}"), &m, err, sizeof(err)), 0);
}
END_TEST

START_TEST(test_case_selection)
{
    const char *text =
        "{\"cases\":[{\"name\":\"a\",\"path\":{\"type\":\"circle\",\"r_m\":1},\"speed_mps\":-0.3,"
        "\"duration_s\":10,\"initial\":{\"x_m\":1,\"y_m\":0,\"heading_deg\":-90}},"
        "{\"name\":\"b\",\"path\":{\"type\":\"line\",\"x0_m\":0,\"y0_m\":0,\"heading_deg\":0},"
        "\"speed_mps\":0.3,\"drive\":\"reverse\",\"duration_s\":20,\"initial\":{\"x_m\":0,"
        "\"y_m\":0,\"heading_deg\":180},\"sensors\":\"encoders\"}]}";
    char path[512], err[512], want[768];
    marv_mission m;
    write_file("loader_cases.json", text, path, sizeof(path));
    ck_assert_int_eq(marv_mission_load_file(path, NULL, fresh_arena(), &m, err, sizeof(err)), 0);
    ck_assert_str_eq(m.name, "a");
    ck_assert_int_eq(marv_mission_load_file(path, "b", fresh_arena(), &m, err, sizeof(err)), 0);
    ck_assert_str_eq(m.name, "b");
    ck_assert_int_eq(m.drive, MARV_DRIVE_REVERSE);
    ck_assert_double_eq(m.speed_mps, 0.3);
    ck_assert_int_eq(marv_mission_load_file(path, "zz", fresh_arena(), &m, err, sizeof(err)),
                     MARV_MISSION_E_NO_CASE);
    snprintf(want, sizeof(want), "scenario error: %s: no case 'zz' (cases: a, b)", path);
    ck_assert_str_eq(err, want);
    remove(path);
    ck_assert_int_eq(marv_mission_load_file("/nonexistent/m.json", NULL, fresh_arena(), &m, err, sizeof(err)),
                     MARV_MISSION_E_IO);
    ck_assert_str_eq(err, "scenario error: /nonexistent/m.json: cannot open: No such file or "
                          "directory");
    write_file("loader_bad.json", "{\"name\":\"x\",,}", path, sizeof(path));
    ck_assert_int_eq(marv_mission_load_file(path, NULL, fresh_arena(), &m, err, sizeof(err)),
                     MARV_MISSION_E_SYNTAX);
    remove(path);
    write_file("loader_dup.json", with(",\"duration_s\":-1"), path, sizeof(path));
    ck_assert_int_eq(marv_mission_load_file(path, NULL, fresh_arena(), &m, err, sizeof(err)),
                     MARV_MISSION_E_SYNTAX); /* duplicate key duration_s */
    remove(path);
    write_file("loader_invalid.json",
               "{\"name\":\"m\",\"path\":{\"type\":\"circle\",\"r_m\":2},\"speed_mps\":-0.3,"
               "\"duration_s\":-1,\"initial\":{\"x_m\":2,\"y_m\":0,\"heading_deg\":-90}}",
               path, sizeof(path));
    ck_assert_int_eq(marv_mission_load_file(path, NULL, fresh_arena(), &m, err, sizeof(err)),
                     MARV_MISSION_E_INVALID);
    snprintf(want, sizeof(want), "scenario error: %s: duration_s: must be > 0", path);
    ck_assert_str_eq(err, want);
    remove(path);
}
END_TEST

/* File units -> the core's: degrees to radians, seconds to ms, null limits disabled. */
START_TEST(test_to_params)
{
    marv_mission m;
    marv_mission_params p;
    char err[512];
    ck_assert_int_eq(parse1(with(",\"method\":\"paper_rad\",\"limits\":{\"u_mps\":null,"
                                 "\"w_dps\":45,\"jackknife_deg\":60},\"sim\":{\"control_dt_s\":"
                                 "0.05},\"saturation\":\"curvature\",\"drive\":\"forward\","
                                 "\"encoders\":{\"hitch_offset_deg\":[90,-180],\"hitch_sign\":"
                                 "[1,-1],\"hitch_counts_per_rev\":16384,\"wheel_ticks_per_rev\":"
                                 "500},\"vehicle\":{\"n_trailers\":2,\"L0_m\":0.25,\"model_theta\":"
                                 "[1,2,3,4,5,6]},\"gains\":{\"K1\":0.5,\"gain_input\":\"command\"}"),
                            &m, err, sizeof(err)),
                     0);
    ck_assert_int_eq(marv_mission_to_params(&m, &p), 0);
    ck_assert_int_eq(p.path.type, MARV_PATH_CIRCLE);
    ck_assert_float_eq(p.path.r_m, 2.0f);
    ck_assert_float_eq(p.speed_mps, -0.3f);
    ck_assert_int_eq(p.drive, MARV_DRIVE_FORWARD);
    ck_assert_float_eq(p.duration_s, 10.0f);
    ck_assert_int_eq(p.chain.n_trailers, 2);
    ck_assert_float_eq(p.chain.Lh[0], 0.25f);
    ck_assert_float_eq(p.chain.Lh[1], 0.28f);
    ck_assert_float_eq(p.chain.L[2], 0.455f);
    ck_assert_float_eq(p.chain.b, 0.20f);
    ck_assert_float_eq(p.theta[5], 6.0f);
    ck_assert_uint_eq(p.calib.wheel_ticks_per_rev, 500u);
    ck_assert_uint_eq(p.calib.hitch_counts_per_rev, 16384u);
    ck_assert_float_eq(p.calib.hitch_offset_rad[1], (float)(PI / 2.0));
    ck_assert_float_eq(p.calib.hitch_offset_rad[2], (float)(-PI));
    ck_assert_int_eq(p.calib.hitch_sign[1], 1);
    ck_assert_int_eq(p.calib.hitch_sign[2], -1);
    ck_assert_int_eq(p.gains.method, MARV_GAINS_PAPER);
    ck_assert_int_eq(p.gains.unit, MARV_GAINS_UNIT_RAD);
    ck_assert_int_eq(p.gains.update, MARV_GAINS_UPDATE_NOMINAL);
    ck_assert_int_eq(p.gains.input, MARV_GAIN_INPUT_COMMAND);
    ck_assert_float_eq(p.gains.K1, 0.5f);
    ck_assert_float_eq(p.gains.K2, 0.8f);
    ck_assert_int_eq(p.limits.u_enabled, 0);
    ck_assert_float_eq(p.limits.u_max_mps, 0.0f);
    ck_assert_int_eq(p.limits.w_enabled, 1);
    ck_assert_float_eq(p.limits.w_max_rps, (float)(PI / 4.0));
    ck_assert_int_eq(p.limits.saturation, MARV_SAT_CURVATURE);
    ck_assert_float_eq(p.limits.jackknife_rad, (float)(PI / 3.0));
    ck_assert_uint_eq(p.period_ms, 50u);
    ck_assert_float_eq(p.start.x_m, 2.0f);
    ck_assert_float_eq(p.start.psi_N_rad, (float)(-PI / 2.0));
    ck_assert_float_eq(p.start.gamma_rad[1], 0.0f);
    /* a line's heading and a polyline's points */
    ck_assert_int_eq(parse1("{\"name\":\"l\",\"path\":{\"type\":\"line\",\"x0_m\":1,\"y0_m\":-2,"
                            "\"heading_deg\":30},\"speed_mps\":0.2,\"duration_s\":5,\"initial\":"
                            "{\"x_m\":0,\"y_m\":0,\"heading_deg\":0,\"gamma2_deg\":-45}}",
                            &m, err, sizeof(err)),
                     0);
    ck_assert_int_eq(marv_mission_to_params(&m, &p), 0);
    ck_assert_float_eq(p.path.heading_rad, (float)(PI / 6.0));
    ck_assert_float_eq(p.path.y0_m, -2.0f);
    ck_assert_float_eq(p.start.gamma_rad[2], (float)(-PI / 4.0));
    ck_assert_int_eq(parse1("{\"name\":\"p\",\"path\":{\"type\":\"polyline\",\"points\":[[0,0],"
                            "[1.5,0],[1.5,-2]]},\"speed_mps\":0.2,\"duration_s\":5,\"initial\":"
                            "{\"x_m\":0,\"y_m\":0,\"heading_deg\":0}}",
                            &m, err, sizeof(err)),
                     0);
    ck_assert_int_eq(marv_mission_to_params(&m, &p), 0);
    ck_assert_uint_eq(p.path.n_points, 3u);
    ck_assert_float_eq(p.path.x_m[1], 1.5f);
    ck_assert_float_eq(p.path.y_m[2], -2.0f);
    ck_assert_float_eq(p.path.x_m[3], 0.0f);
    ck_assert_int_eq(marv_mission_to_params(NULL, &p), -1);
}
END_TEST

START_TEST(test_apply_method)
{
    marv_mission m;
    char err[512];
    ck_assert_int_eq(parse1(with(",\"gains\":{\"gain_unit\":\"rad\"}"), &m, err, sizeof(err)), 0);
    ck_assert_int_eq(m.gains.gain_unit, MARV_GAINS_UNIT_RAD);
    ck_assert_int_eq(marv_mission_apply_method(&m, "paper_compound"), 0);
    ck_assert_int_eq(m.method, MARV_MISSION_METHOD_PAPER_COMPOUND);
    ck_assert_int_eq(m.gains.gain_update, MARV_GAINS_UPDATE_COMPOUND);
    ck_assert_int_eq(m.gains.gain_unit, MARV_GAINS_UNIT_DEG); /* the method's reading */
    ck_assert_int_eq(marv_mission_apply_method(&m, "nope"), -1);
    ck_assert_int_eq(m.method, MARV_MISSION_METHOD_PAPER_COMPOUND);
    ck_assert_int_eq(marv_mission_apply_method(&m, "fixed"), 0);
    ck_assert_int_eq(m.method, MARV_MISSION_METHOD_FIXED);
    ck_assert_int_eq(marv_mission_method_find("fixed")->adjusts_gains, 0);
}
END_TEST

/* The mission's own canonical JSON: no simulator key, the guard explicit, a fixed point. */
START_TEST(test_mission_json)
{
    marv_mission a, b;
    char err[512];
    static char ja[MARV_MISSION_JSON_MAX], jb[MARV_MISSION_JSON_MAX];
    ck_assert_int_eq(parse1(with(",\"sensors\":\"encoders\",\"seed\":5,\"jackknife_deg\":70,"
                                 "\"drive\":\"reverse\",\"encoders\":{\"hitch_sign\":[-1,1]}"),
                            &a, err, sizeof(err)),
                     0);
    ck_assert_int_gt(marv_mission_to_json(&a, NULL, ja, sizeof(ja)), 0);
    ck_assert_ptr_null(strstr(ja, "sensors"));
    ck_assert_ptr_null(strstr(ja, "seed"));
    ck_assert_ptr_null(strstr(ja, "rk4_dt_s"));
    ck_assert_ptr_null(strstr(ja, "noise"));
    ck_assert_ptr_null(strstr(ja, "\"theta\""));
    ck_assert_ptr_nonnull(strstr(ja, "\"limits\":{\"u_mps\":0.75,\"w_dps\":100,"
                                     "\"jackknife_deg\":70}"));
    ck_assert_ptr_nonnull(strstr(ja, "\"sim\":{\"control_dt_s\":0.1}"));
    ck_assert_ptr_nonnull(strstr(ja, "\"drive\":\"reverse\""));
    ck_assert_ptr_nonnull(strstr(ja, "\"hitch_sign\":[-1,1]"));
    ck_assert_msg(parse1(ja, &b, err, sizeof(err)) == 0, "%s: %s", ja, err);
    ck_assert_int_eq(marv_mission_to_json(&b, NULL, jb, sizeof(jb)), (int)strlen(ja));
    ck_assert_str_eq(ja, jb);
    ck_assert(memcmp(&a, &b, sizeof(a)) == 0);
    /* a buffer too small: -1, never an overrun; NULL mission: -1 */
    ck_assert_int_eq(marv_mission_to_json(&a, NULL, jb, strlen(ja)), -1);
    ck_assert_int_eq(marv_mission_to_json(&a, NULL, jb, strlen(ja) + 1), (int)strlen(ja));
    ck_assert_int_eq(marv_mission_to_json(NULL, NULL, jb, sizeof(jb)), -1);
}
END_TEST

/* MARV_MISSION_JSON_MAX holds the longest text: every number 24 characters, 32 points, 4
 * trailers, a name of control characters (6 characters each), everything optional written
 * (3,732 bytes); the scenario's hooks add under 400 bytes. */
START_TEST(test_mission_json_max)
{
    static marv_mission m;
    static char buf[MARV_MISSION_JSON_MAX];
    const double x = -1.2345678901234567e-300;
    int i, j, n;
    marv_mission_default(&m);
    memset(m.name, 1, sizeof(m.name) - 1);
    m.name[sizeof(m.name) - 1] = '\0';
    m.path.type = MARV_PATH_POLYLINE;
    m.path.n_points = MARV_MISSION_POLYLINE_MAX;
    for (i = 0; i < MARV_MISSION_POLYLINE_MAX; ++i) {
        m.path.points[i][0] = x;
        m.path.points[i][1] = x;
    }
    m.speed_mps = m.duration_s = m.initial.x_m = m.initial.y_m = m.initial.heading_deg = x;
    m.drive = MARV_DRIVE_FORWARD;
    m.vehicle.n_trailers = MARV_MISSION_MAX_TRAILERS;
    for (i = 0; i < MARV_MISSION_MAX_ELEMENTS; ++i) {
        m.initial.gamma_deg[i] = m.vehicle.L[i] = m.vehicle.Lh[i] = x;
        m.encoders.hitch_offset_deg[i] = x;
        m.encoders.hitch_sign[i] = -1;
    }
    for (j = 0; j < 6; ++j) {
        m.vehicle.model_theta[j] = x;
    }
    m.vehicle.b_m = m.vehicle.track_m = m.vehicle.wheel_radius_m = x;
    m.gains.K1 = m.gains.K2 = m.gains.ku = m.gains.kw = x;
    m.gains.lambda_K1 = m.gains.lambda_ku = m.gains.lambda_kw = x;
    m.limits.u_enabled = m.limits.w_enabled = 1;
    m.limits.u_mps = m.limits.w_dps = m.limits.jackknife_deg = m.control_dt_s = x;
    m.encoders.wheel_ticks_per_rev = m.encoders.hitch_counts_per_rev = 4294967295u;
    n = marv_mission_to_json(&m, NULL, buf, sizeof(buf));
    ck_assert_int_gt(n, 3500); /* 3,732 */
    ck_assert_int_lt(n + 400, (int)MARV_MISSION_JSON_MAX * 3 / 4); /* a margin */
    ck_assert_uint_eq(strlen(buf), (size_t)n);
}
END_TEST

/* What the host checks allow but the controller rejects (an on-axle hitch, L0 = 0): the core
 * check names the section and the code (MARV_CHAIN_E_LH_ONAXLE(0) = -130). */
START_TEST(test_core_check)
{
    marv_mission m;
    char err[512];
    ck_assert_int_eq(parse1(with(""), &m, err, sizeof(err)), 0);
    ck_assert_int_eq(marv_mission_core_check(&m, "f.json", NULL, err, sizeof(err)), 0);
    ck_assert_int_eq(parse1(with(",\"vehicle\":{\"L0_m\":0}"), &m, err, sizeof(err)), 0);
    ck_assert_int_eq(marv_mission_core_check(&m, "f.json", NULL, err, sizeof(err)),
                     MARV_MISSION_E_INVALID);
    ck_assert_str_eq(err, "scenario error: f.json: vehicle: rejected by the controller "
                          "(code -130)");
    ck_assert_int_eq(parse1(with(",\"vehicle\":{\"b_m\":0}"), &m, err, sizeof(err)), 0);
    ck_assert_int_eq(marv_mission_core_check(&m, NULL, "cases[1]", err, sizeof(err)),
                     MARV_MISSION_E_INVALID);
    ck_assert_str_eq(err, "scenario error: cases[1].vehicle: rejected by the controller "
                          "(code -140)");
}
END_TEST

/* ------------------------------------------------------------------------------------------ */
/* Memory: the caller's arena only                                                            */

/* A sweep's cases file as `tools/marv cases --set any --n N --seed 1 --trailers 4 --sensors
 * encoders --hitch-noise 1` writes it (the biggest the project generates per case), into
 * path. Returns its size. */
static size_t write_cases_file(const char *name, int n, char *path, size_t pn)
{
    FILE *f;
    int k;
    long size;
    snprintf(path, pn, "%s/%s", MARV_TEST_TMPDIR, name);
    f = fopen(path, "wb");
    ck_assert_ptr_nonnull(f);
    fputs("{\"cases\": [\n", f);
    for (k = 1; k <= n; ++k) {
        fprintf(f,
                "{\"name\": \"any_s1_%04d\", \"path\": {\"type\": \"lemniscate\", \"a_m\": 2.0}, "
                "\"speed_mps\": -0.35, \"duration_s\": 60.0, \"initial\": {\"x_m\": %.6f, "
                "\"y_m\": %.6f, \"heading_deg\": %.4f, \"gamma1_deg\": 0.0, \"gamma2_deg\": 0.0, "
                "\"gamma3_deg\": 0.0, \"gamma4_deg\": 0.0}, \"vehicle\": {\"n_trailers\": 4, "
                "\"L_m\": [0.455, 0.455, 0.455, 0.455], \"Lh_m\": [0.28, 0.28, 0.28]}, "
                "\"method\": \"paper\", \"seed\": %d, \"sensors\": \"encoders\", \"noise\": "
                "{\"hitch_counts_std\": 1.0}}%s\n",
                k, -0.610961 + 0.001 * k, 1.288704 - 0.001 * k, -179.5 + 0.359 * k,
                1000000 + k, k < n ? "," : "");
    }
    fputs("]}\n", f);
    size = ftell(f);
    fclose(f);
    ck_assert_int_gt(size, 0);
    return (size_t)size;
}

/* The biggest file the robot's programs must take (a 1000-case sweep file) loads within
 * MARV_MISSION_ARENA_BYTES with the margin mission.h documents; the arena is empty after. */
START_TEST(test_thousand_cases_within_the_arena)
{
    marv_mission m;
    marv_arena *a = fresh_arena();
    char path[1024], err[512];
    size_t size = write_cases_file("loader_1000.json", 1000, path, sizeof(path));
    ck_assert_uint_gt(size, 400000); /* as big as the generator's: 447,580 bytes */
    ck_assert_msg(marv_mission_load_file(path, "any_s1_1000", a, &m, err, sizeof(err)) == 0,
                  "%s", err);
    ck_assert_str_eq(m.name, "any_s1_1000");
    ck_assert_int_eq(m.vehicle.n_trailers, 4);
    ck_assert_uint_eq(a->used, 0);
    ck_assert_uint_eq(a->top, 0);
    /* the file, its tree and 1000 cases at once: a fraction of the arena */
    ck_assert_uint_gt(a->high_water, size + 1000 * sizeof(marv_mission));
    ck_assert_uint_lt(a->high_water, MARV_MISSION_ARENA_BYTES / 2);
    printf("loader_1000.json (%lu bytes): high-water %lu of %lu bytes\n", (unsigned long)size,
           (unsigned long)a->high_water, (unsigned long)a->cap);
    remove(path);
}
END_TEST

/* An arena too small: a clear error (which limit, how big), the arena given back, no crash. */
START_TEST(test_arena_too_small)
{
    static unsigned char mem[64 * 1024];
    marv_arena a;
    marv_mission m;
    char path[1024], err[512], want[1200];
    size_t size = write_cases_file("loader_small.json", 100, path, sizeof(path));
    /* the file does not fit at all */
    marv_arena_init(&a, mem, size / 2);
    ck_assert_int_eq(marv_mission_load_file(path, NULL, &a, &m, err, sizeof(err)),
                     MARV_MISSION_E_NOMEM);
    snprintf(want, sizeof(want), "scenario error: %s: file too large (> %lu bytes)", path,
             (unsigned long)(size / 2 - 1));
    ck_assert_str_eq(err, want);
    ck_assert_uint_eq(a.used, 0);
    /* exactly the file and its NUL fit: too large for the tree */
    marv_arena_init(&a, mem, size + 1);
    ck_assert_int_eq(marv_mission_load_file(path, NULL, &a, &m, err, sizeof(err)),
                     MARV_MISSION_E_NOMEM);
    snprintf(want, sizeof(want),
             "scenario error: %s: too large: needs more than %lu bytes of parser memory", path,
             (unsigned long)(size + 1));
    ck_assert_str_eq(err, want);
    ck_assert_uint_eq(a.used, 0);
    ck_assert_uint_eq(a.top, 0);
    /* one byte less than the file and its NUL: the file does not fit */
    marv_arena_init(&a, mem, size);
    ck_assert_int_eq(marv_mission_load_file(path, NULL, &a, &m, err, sizeof(err)),
                     MARV_MISSION_E_NOMEM);
    ck_assert_ptr_nonnull(strstr(err, "file too large"));
    remove(path);
}
END_TEST

/* The document level (tree + cases) at every arena size: the same missions, or a clean
 * "too large" with the arena given back. */
START_TEST(test_parse_in_every_arena_size)
{
    const char *text =
        "{\"cases\":[{\"name\":\"a\",\"path\":{\"type\":\"polyline\",\"points\":[[0,0],[1,0],"
        "[1,1]]},\"speed_mps\":-0.3,\"duration_s\":10,\"initial\":{\"x_m\":0,\"y_m\":0,"
        "\"heading_deg\":180}},{\"name\":\"b\",\"path\":{\"type\":\"circle\",\"r_m\":1},"
        "\"speed_mps\":-0.3,\"duration_s\":10,\"initial\":{\"x_m\":1,\"y_m\":0,\"heading_deg\":"
        "-90},\"gains\":{\"K1\":0.5},\"sensors\":\"encoders\"}]}";
    size_t len = strlen(text), need, cap, n_ok = 0;
    marv_mission_set ref, set;
    static marv_mission ref_cases[2];
    char err[512], want[128];
    marv_arena *big = fresh_arena();
    ck_assert_msg(marv_mission_parse(text, len, NULL, big, &ref, err, sizeof(err)) == 0, "%s",
                  err);
    ck_assert_uint_eq(ref.count, 2);
    memcpy(ref_cases, ref.cases, sizeof(ref_cases));
    need = big->high_water;
    for (cap = 0; cap <= need + 64; ++cap) {
        unsigned char *mem = (unsigned char *)malloc(cap > 0 ? cap : 1); /* ASan: exact size */
        marv_arena a;
        int rc;
        ck_assert_ptr_nonnull(mem);
        marv_arena_init(&a, mem, cap);
        rc = marv_mission_parse(text, len, NULL, &a, &set, err, sizeof(err));
        if (rc == 0) {
            ck_assert_uint_eq(set.count, 2);
            ck_assert(memcmp(set.cases, ref_cases, sizeof(ref_cases)) == 0);
            ++n_ok;
        } else {
            ck_assert_int_eq(rc, MARV_MISSION_E_NOMEM);
            snprintf(want, sizeof(want),
                     "scenario error: too large: needs more than %lu bytes of parser memory",
                     (unsigned long)cap);
            ck_assert_str_eq(err, want);
            ck_assert_ptr_null(set.cases);
            ck_assert_uint_eq(set.count, 0);
            ck_assert_uint_eq(a.used, 0);
            ck_assert_uint_eq(a.top, 0);
            ck_assert_uint_lt(cap, need + MARV_ARENA_ALIGN_MAX);
        }
        ck_assert_uint_le(a.high_water, cap);
        free(mem);
    }
    ck_assert_uint_ge(n_ok, 64);
}
END_TEST

static Suite *suite(void)
{
    Suite *s = suite_create("mission_loader");
    TCase *tc = tcase_create("loader");
    TCase *mem = tcase_create("memory");
    tcase_add_test(tc, test_loads_a_scenario_file);
    tcase_add_test(tc, test_simulator_keys_are_skipped);
    tcase_add_test(tc, test_mission_checks);
    tcase_add_test(tc, test_case_selection);
    tcase_add_test(tc, test_to_params);
    tcase_add_test(tc, test_apply_method);
    tcase_add_test(tc, test_mission_json);
    tcase_add_test(tc, test_mission_json_max);
    tcase_add_test(tc, test_core_check);
    tcase_add_test(mem, test_thousand_cases_within_the_arena);
    tcase_add_test(mem, test_arena_too_small);
    tcase_add_test(mem, test_parse_in_every_arena_size);
    tcase_set_timeout(mem, 120);
    suite_add_tcase(s, tc);
    suite_add_tcase(s, mem);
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
