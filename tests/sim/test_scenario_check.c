/* The marv_scenario_check CLI: one "ok:" line per case, the error otherwise, exit 0 / 2. */
#define _POSIX_C_SOURCE 200809L
#include <check.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>

static void write_file(const char *name, const char *text, char *path, size_t n)
{
    FILE *f;
    snprintf(path, n, "%s/%s", MARV_SIM_TEST_TMPDIR, name);
    f = fopen(path, "wb");
    ck_assert_ptr_nonnull(f);
    fputs(text, f);
    fclose(f);
}

/* Runs the CLI with args (stderr merged into stdout); returns the exit status. */
static int run(const char *args, char *out, size_t n)
{
    char cmd[2048];
    FILE *p;
    size_t len = 0;
    int status;
    snprintf(cmd, sizeof(cmd), "'%s' %s 2>&1", MARV_SCENARIO_CHECK_EXE, args);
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

static const char *CASES =
    "{\"cases\":[\n"
    " {\"name\":\"paper_a\",\"path\":{\"type\":\"lemniscate\",\"a_m\":2.0},\"speed_mps\":-0.35,"
    "\"duration_s\":90,\"initial\":{\"x_m\":2,\"y_m\":0,\"heading_deg\":-90}},\n"
    " {\"name\":\"circ\",\"path\":{\"type\":\"circle\",\"r_m\":1.5},\"speed_mps\":-0.3,"
    "\"duration_s\":60,\"initial\":{\"x_m\":1.5,\"y_m\":0,\"heading_deg\":-90},"
    "\"method\":\"fixed\"}\n]}\n";

START_TEST(test_ok_lines)
{
    char path[512], args[600], out[4096];
    write_file("cli_ok.json", CASES, path, sizeof(path));
    snprintf(args, sizeof(args), "'%s'", path);
    ck_assert_int_eq(run(args, out, sizeof(out)), 0);
    ck_assert_str_eq(out,
                     "ok: paper_a (lemniscate a=2.00 m, speed -0.35 m/s, 90.0 s, method paper)\n"
                     "ok: circ (circle r=1.50 m, speed -0.30 m/s, 60.0 s, method fixed)\n");
    remove(path);
}
END_TEST

START_TEST(test_invalid_exit_2)
{
    char path[512], args[600], out[4096], want[1024];
    write_file("cli_bad.json",
               "{\"name\":\"x\",\"path\":{\"type\":\"lemniscate\",\"a_m\":-2},\"speed_mps\":-0.35,"
               "\"duration_s\":90,\"initial\":{\"x_m\":2,\"y_m\":0,\"heading_deg\":-90}}",
               path, sizeof(path));
    snprintf(args, sizeof(args), "'%s'", path);
    ck_assert_int_eq(run(args, out, sizeof(out)), 2);
    snprintf(want, sizeof(want), "scenario error: %s: path.a_m: must be > 0\n", path);
    ck_assert_str_eq(out, want);
    remove(path);
}
END_TEST

START_TEST(test_missing_file_exit_2)
{
    char out[4096];
    ck_assert_int_eq(run("/nonexistent/none.json", out, sizeof(out)), 2);
    ck_assert_str_eq(out, "scenario error: /nonexistent/none.json: cannot open: No such file "
                          "or directory\n");
    ck_assert_int_eq(run("", out, sizeof(out)), 2);
    ck_assert_ptr_nonnull(strstr(out, "usage: marv_scenario_check FILE..."));
}
END_TEST

/* Several files: every valid case is listed, any error makes the exit status 2. */
START_TEST(test_several_files)
{
    char p1[512], p2[512], args[1200], out[4096];
    write_file("cli_m1.json", CASES, p1, sizeof(p1));
    write_file("cli_m2.json", "{\"name\": \"x\",\n \"path\": {}", p2, sizeof(p2));
    snprintf(args, sizeof(args), "'%s' '%s'", p1, p2);
    ck_assert_int_eq(run(args, out, sizeof(out)), 2);
    ck_assert_ptr_nonnull(strstr(out, "ok: paper_a"));
    ck_assert_ptr_nonnull(strstr(out, "ok: circ"));
    ck_assert_ptr_nonnull(strstr(out, "cli_m2.json:2:12: unexpected end of input"));
    remove(p1);
    remove(p2);
}
END_TEST

static Suite *suite(void)
{
    Suite *s = suite_create("sim_scenario_check");
    TCase *tc = tcase_create("cli");
    tcase_add_test(tc, test_ok_lines);
    tcase_add_test(tc, test_invalid_exit_2);
    tcase_add_test(tc, test_missing_file_exit_2);
    tcase_add_test(tc, test_several_files);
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
