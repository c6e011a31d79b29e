/* marv_mission_gen: the sources it generated at build time (compiled with the firmware's
 * strict flags into this program) hold exactly what the loader gives for the same files; the
 * generated mission configures the controller; bad mission files exit 2 naming the key. */
#include <check.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>

#include "marv/marv_mission.h"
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

extern const marv_mission_params mission_paper_a_perp;
extern const marv_mission_params mission_polyline;

/* Bitwise equality of two floats (so that -0.0 and 0.0 differ, NaN equals itself). */
static int same_real(marv_real a, marv_real b) { return memcmp(&a, &b, sizeof(a)) == 0; }

#define REAL(field)                                                                           \
    ck_assert_msg(same_real(a->field, b->field), #field ": %.9g vs %.9g", (double)a->field,  \
                  (double)b->field)
#define INT(field)                                                                            \
    ck_assert_msg((long)a->field == (long)b->field, #field ": %ld vs %ld", (long)a->field,    \
                  (long)b->field)

/* Every field of marv_mission_params, one by one. */
static void assert_same_params(const marv_mission_params *a, const marv_mission_params *b)
{
    int i;
    INT(path.type);
    REAL(path.a_m);
    REAL(path.r_m);
    REAL(path.x0_m);
    REAL(path.y0_m);
    REAL(path.heading_rad);
    INT(path.n_points);
    for (i = 0; i < MARV_MISSION_MAX_POINTS; ++i) {
        REAL(path.x_m[i]);
        REAL(path.y_m[i]);
    }
    REAL(speed_mps);
    INT(drive);
    REAL(duration_s);
    INT(chain.n_trailers);
    for (i = 0; i <= MARV_MAX_TRAILERS; ++i) {
        REAL(chain.L[i]);
    }
    for (i = 0; i < MARV_MAX_TRAILERS; ++i) {
        REAL(chain.Lh[i]);
    }
    REAL(chain.b);
    REAL(chain.track_m);
    REAL(chain.wheel_radius_m);
    for (i = 0; i < 6; ++i) {
        REAL(theta[i]);
    }
    INT(calib.wheel_ticks_per_rev);
    INT(calib.hitch_counts_per_rev);
    for (i = 0; i <= MARV_MAX_TRAILERS; ++i) {
        REAL(calib.hitch_offset_rad[i]);
        INT(calib.hitch_sign[i]);
    }
    REAL(gains.K1);
    REAL(gains.K2);
    REAL(gains.ku);
    REAL(gains.kw);
    REAL(gains.lambda_K1);
    REAL(gains.lambda_ku);
    REAL(gains.lambda_kw);
    INT(gains.method);
    INT(gains.unit);
    INT(gains.sign);
    INT(gains.update);
    INT(gains.input);
    INT(limits.u_enabled);
    REAL(limits.u_max_mps);
    INT(limits.w_enabled);
    REAL(limits.w_max_rps);
    INT(limits.saturation);
    REAL(limits.jackknife_rad);
    INT(period_ms);
    REAL(start.x_m);
    REAL(start.y_m);
    REAL(start.psi_N_rad);
    for (i = 0; i <= MARV_MAX_TRAILERS; ++i) {
        REAL(start.gamma_rad[i]);
    }
}

static void loaded(const char *file, marv_mission_params *p)
{
    marv_mission m;
    char path[1024], err[512];
    snprintf(path, sizeof(path), "%s/scenarios/%s", MARV_SOURCE_DIR, file);
    ck_assert_msg(marv_mission_load_file(path, NULL, fresh_arena(), &m, err, sizeof(err)) == 0, "%s", err);
    memset(p, 0, sizeof(*p));
    ck_assert_int_eq(marv_mission_to_params(&m, p), 0);
}

START_TEST(test_generated_equals_loaded)
{
    marv_mission_params p;
    loaded("paper_a_perp.json", &p);
    assert_same_params(&mission_paper_a_perp, &p);
    /* the struct has no padding on this ABI: the whole object compares equal too */
    ck_assert(memcmp(&mission_paper_a_perp, &p, sizeof(p)) == 0);
    loaded("mission_polyline_reverse.json", &p);
    assert_same_params(&mission_polyline, &p);
    ck_assert(memcmp(&mission_polyline, &p, sizeof(p)) == 0);
}
END_TEST

/* What the files say, read from the generated structs (independent of the loader). */
START_TEST(test_generated_values)
{
    const marv_mission_params *a = &mission_paper_a_perp, *q = &mission_polyline;
    ck_assert_int_eq(a->path.type, MARV_PATH_LEMNISCATE);
    ck_assert_float_eq(a->path.a_m, 2.0f);
    ck_assert_float_eq(a->speed_mps, -0.35f);
    ck_assert_int_eq(a->drive, MARV_DRIVE_AUTO);
    ck_assert_float_eq(a->start.psi_N_rad, (float)PI); /* 180 deg */
    ck_assert_uint_eq(a->period_ms, 100u);
    ck_assert_int_eq(a->limits.saturation, MARV_SAT_OFF);
    ck_assert_float_eq(a->limits.jackknife_rad, (float)(PI / 2.0)); /* 90 deg */
    ck_assert_int_eq(q->path.type, MARV_PATH_POLYLINE);
    ck_assert_uint_eq(q->path.n_points, 5u);
    ck_assert_float_eq(q->path.x_m[4], 9.0f);
    ck_assert_float_eq(q->path.y_m[2], 0.5f);
    ck_assert_int_eq(q->drive, MARV_DRIVE_REVERSE);
    ck_assert_float_eq(q->speed_mps, 0.35f);
    ck_assert_float_eq(q->limits.jackknife_rad, (float)(80.0 * PI / 180.0));
    ck_assert_float_eq(q->calib.hitch_offset_rad[1], (float)(PI / 2.0));
    ck_assert_float_eq(q->calib.hitch_offset_rad[2], (float)(-PI / 4.0));
    ck_assert_int_eq(q->calib.hitch_sign[1], -1);
    ck_assert_int_eq(q->calib.hitch_sign[2], 1);
}
END_TEST

/* The generated mission configures the controller; the start pose is the straight chain
 * behind (2, 0) facing 180 deg: tractor at 2 - (0.20 + 0.455 + 0.28 + 0.455 + 0.30) = 0.31. */
START_TEST(test_generated_mission_drives_the_core)
{
    marv_controller_config cfg;
    marv_pose tr;
    marv_real g[MARV_MAX_TRAILERS + 1];
    ck_assert_int_eq(marv_mission_controller_config(&mission_paper_a_perp, &cfg), MARV_OK);
    ck_assert_int_eq(marv_mission_start_pose(&mission_paper_a_perp, &cfg, &tr, g), MARV_OK);
    ck_assert_float_eq_tol(tr.x, 0.31f, 1e-5f);
    ck_assert_float_eq_tol(tr.y, 0.0f, 1e-5f);
    ck_assert_float_eq_tol(fabsf(tr.psi), 3.14159265f, 1e-6f);
    ck_assert_int_eq(marv_mission_controller_config(&mission_polyline, &cfg), MARV_OK);
    ck_assert_uint_eq(cfg.est.hitch_zero[0], 1024u); /* 90 deg of 4096 */
    ck_assert_uint_eq(cfg.est.hitch_zero[1], 3584u); /* -45 deg: 4096 - 512 */
    ck_assert_int_eq(cfg.est.hitch_sign[0], -1);
    ck_assert_int_eq(cfg.drive, MARV_DRIVE_REVERSE);
}
END_TEST

/* Runs the generator (stderr into out); returns the exit status. */
static int gen(const char *args, char *out, size_t n)
{
    char cmd[4096];
    FILE *p;
    size_t len = 0;
    int status;
    snprintf(cmd, sizeof(cmd), "'%s' %s 2>&1", MARV_MISSION_GEN_EXE, args);
    p = popen(cmd, "r");
    ck_assert_ptr_nonnull(p);
    while (len + 1 < n) {
        size_t got = fread(out + len, 1, n - 1 - len, p);
        if (got == 0) {
            break;
        }
        len += got;
    }
    out[len] = '\0';
    status = pclose(p);
    ck_assert(WIFEXITED(status));
    return WEXITSTATUS(status);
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

static int exists(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (f != NULL) {
        fclose(f);
        return 1;
    }
    return 0;
}

/* A bad file: exit 2, the message names the key, no output written. */
static void rejects(const char *name, const char *text, const char *extra, const char *needle)
{
    char path[600], outc[700], args[2048], out[4096];
    write_file(name, text, path, sizeof(path));
    snprintf(outc, sizeof(outc), "%s/%s.c", MARV_TEST_TMPDIR, name);
    remove(outc);
    snprintf(args, sizeof(args), "'%s' --out '%s' %s", path, outc, extra);
    ck_assert_int_eq(gen(args, out, sizeof(out)), 2);
    ck_assert_msg(strstr(out, needle) != NULL, "'%s' not in: %s", needle, out);
    ck_assert_msg(!exists(outc), "%s written", outc);
    remove(path);
}

#define GOOD                                                                                  \
    "{\"name\":\"m\",\"path\":{\"type\":\"circle\",\"r_m\":2},\"speed_mps\":-0.3,"           \
    "\"duration_s\":10,\"initial\":{\"x_m\":2,\"y_m\":0,\"heading_deg\":-90}"

START_TEST(test_bad_missions_exit_2)
{
    char out[4096], args[1024], path[600];
    rejects("gen_bad_r", "{\"name\":\"m\",\"path\":{\"type\":\"circle\",\"r_m\":-2},"
                         "\"speed_mps\":-0.3,\"duration_s\":10,\"initial\":{\"x_m\":2,\"y_m\":0,"
                         "\"heading_deg\":-90}}",
            "", "scenario error: ");
    rejects("gen_bad_r2", "{\"name\":\"m\",\"path\":{\"type\":\"circle\",\"r_m\":-2},"
                          "\"speed_mps\":-0.3,\"duration_s\":10,\"initial\":{\"x_m\":2,\"y_m\":0,"
                          "\"heading_deg\":-90}}",
            "", ": path.r_m: must be > 0");
    rejects("gen_bad_key", GOOD ",\"colour\":1}", "", ": colour: unknown key");
    rejects("gen_bad_drive", GOOD ",\"drive\":\"up\"}", "", ": drive: must be one of");
    rejects("gen_bad_sign", GOOD ",\"encoders\":{\"hitch_sign\":[1,3]}}", "",
            ": encoders.hitch_sign[1]: must be 1 or -1");
    rejects("gen_bad_jk", GOOD ",\"limits\":{\"jackknife_deg\":-5}}", "",
            ": limits.jackknife_deg: must be in (0, 180]");
    rejects("gen_on_axle", GOOD ",\"vehicle\":{\"L0_m\":0}}", "",
            ": vehicle: rejected by the controller (code -130)");
    rejects("gen_syntax", "{\"name\":", "", "scenario error: ");
    rejects("gen_no_case", GOOD "}", "--case other", "no case 'other'");
    /* a build without best's ablation switches (Cortex-M) refuses their methods */
    rejects("gen_ablation", GOOD ",\"method\":\"best_no_drive\"}", "--no-ablation",
            "exist only in builds with MARV_BEST_ABLATION=ON");
    rejects("gen_ablation2", GOOD "}", "--method best_no_cap --no-ablation",
            "exist only in builds with MARV_BEST_ABLATION=ON");
    /* usage errors */
    write_file("gen_good.json", GOOD "}", path, sizeof(path));
    snprintf(args, sizeof(args), "'%s'", path);
    ck_assert_int_eq(gen(args, out, sizeof(out)), 2);
    ck_assert_ptr_nonnull(strstr(out, "--out"));
    snprintf(args, sizeof(args), "'%s' --out %s/gen_x.c --name 9lives", path, MARV_TEST_TMPDIR);
    ck_assert_int_eq(gen(args, out, sizeof(out)), 2);
    ck_assert_ptr_nonnull(strstr(out, "not a C identifier"));
    ck_assert_int_eq(gen("--out /tmp/never.c /nonexistent/m.json", out, sizeof(out)), 2);
    ck_assert_ptr_nonnull(strstr(out, "cannot open"));
    /* best itself is fine without the switches, and best_no_<part> with them */
    snprintf(args, sizeof(args), "'%s' --out %s/gen_b.c --method best --no-ablation", path,
             MARV_TEST_TMPDIR);
    ck_assert_int_eq(gen(args, out, sizeof(out)), 0);
    snprintf(args, sizeof(args), "'%s' --out %s/gen_b.c --method best_no_cap", path,
             MARV_TEST_TMPDIR);
    ck_assert_int_eq(gen(args, out, sizeof(out)), 0);
    snprintf(args, sizeof(args), "%s/gen_b.c", MARV_TEST_TMPDIR);
    remove(args);
    /* a good one writes the file */
    snprintf(args, sizeof(args), "'%s' --out %s/gen_good.c --name good", path, MARV_TEST_TMPDIR);
    ck_assert_int_eq(gen(args, out, sizeof(out)), 0);
    snprintf(args, sizeof(args), "%s/gen_good.c", MARV_TEST_TMPDIR);
    ck_assert(exists(args));
    remove(args);
    remove(path);
}
END_TEST

/* Files too big for the generator's fixed memory (MARV_MISSION_ARENA_BYTES): exit 2 with the
 * limit named, no output; --memory reports the high-water mark. */
START_TEST(test_too_big_exits_2)
{
    char path[600], outc[700], args[2048], out[4096], want[1024];
    FILE *f;
    size_t i;
    snprintf(outc, sizeof(outc), "%s/gen_big.c", MARV_TEST_TMPDIR);
    remove(outc);
    /* a file bigger than the whole arena */
    snprintf(path, sizeof(path), "%s/gen_big.json", MARV_TEST_TMPDIR);
    f = fopen(path, "wb");
    ck_assert_ptr_nonnull(f);
    for (i = 0; i < MARV_MISSION_ARENA_BYTES / 64u + 1u; ++i) {
        fputs("                                                               \n", f);
    }
    fputs(GOOD "}", f);
    fclose(f);
    snprintf(args, sizeof(args), "'%s' --out '%s'", path, outc);
    ck_assert_int_eq(gen(args, out, sizeof(out)), 2);
    snprintf(want, sizeof(want), "%s: file too large (> %lu bytes)", path,
             (unsigned long)(MARV_MISSION_ARENA_BYTES - 1u));
    ck_assert_msg(strstr(out, want) != NULL, "'%s' not in: %s", want, out);
    ck_assert(!exists(outc));
    /* a file that fits, with a tree that does not: 1.5 MB of "[0,0,...]" */
    f = fopen(path, "wb");
    ck_assert_ptr_nonnull(f);
    fputs("[0", f);
    for (i = 0; i < 750000u; ++i) {
        fputs(",0", f);
    }
    fputs("]", f);
    fclose(f);
    ck_assert_int_eq(gen(args, out, sizeof(out)), 2);
    snprintf(want, sizeof(want),
             "scenario error: %s: too large: needs more than %lu bytes of parser memory", path,
             (unsigned long)MARV_MISSION_ARENA_BYTES);
    ck_assert_msg(strstr(out, want) != NULL, "'%s' not in: %s", want, out);
    ck_assert(!exists(outc));
    remove(path);
    /* --memory: how much a file needed */
    write_file("gen_mem.json", GOOD "}", path, sizeof(path));
    snprintf(args, sizeof(args), "'%s' --out '%s' --memory", path, outc);
    ck_assert_int_eq(gen(args, out, sizeof(out)), 0);
    snprintf(want, sizeof(want), "loader memory: high-water ");
    ck_assert_msg(strstr(out, want) != NULL, "'%s' not in: %s", want, out);
    snprintf(want, sizeof(want), " of %lu bytes", (unsigned long)MARV_MISSION_ARENA_BYTES);
    ck_assert_msg(strstr(out, want) != NULL, "'%s' not in: %s", want, out);
    remove(outc);
    remove(path);
}
END_TEST

static Suite *suite(void)
{
    Suite *s = suite_create("mission_gen");
    TCase *tc = tcase_create("generator");
    tcase_set_timeout(tc, 30);
    tcase_add_test(tc, test_generated_equals_loaded);
    tcase_add_test(tc, test_generated_values);
    tcase_add_test(tc, test_generated_mission_drives_the_core);
    tcase_add_test(tc, test_bad_missions_exit_2);
    tcase_add_test(tc, test_too_big_exits_2);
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
