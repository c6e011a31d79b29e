/* marv_mission_gen MISSION.json [--case NAME] [--method M] --out FILE.c [--name SYMBOL]
 *                  [--no-ablation] [--memory]
 *
 * Parses and checks one mission (a mission or a scenario file; the simulator-only keys of a
 * scenario are skipped), runs the core's own checks on it, and writes a C99 source that
 * defines `const marv_mission_params SYMBOL = {...};` (designated initializers, every field,
 * floats printed so that they read back exactly) for a firmware build to compile.
 * Exit: 0 written; 2 bad usage or a bad mission ("scenario error: FILE: KEY: problem", also
 * a file too big for the loader's memory); 1 the output cannot be written.
 *
 * Memory: no heap. The loader works in an arena over a static buffer of
 * MARV_MISSION_ARENA_BYTES (marv_mission/mission.h) owned by main(); --memory prints how much
 * of it the file needed (its high-water mark) on stderr. */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "marv/marv_mission.h"
#include "marv_mission/mission.h"
#include "marv/marv_math.h"

static const char usage[] =
    "usage: marv_mission_gen MISSION.json [--case NAME] [--method M] --out FILE.c [--name SYMBOL]\n"
    "                        [--no-ablation]  (refuse best_no_<part>: a build without them)\n"
    "                        [--memory]  (print the loader's memory high-water mark on stderr)\n"
    "Writes FILE.c defining `const marv_mission_params SYMBOL` (default SYMBOL:\n"
    "marv_mission_data) from one case of a mission or scenario file (default: the first).\n"
    "exit: 0 written, 1 cannot write FILE.c, 2 bad usage or bad mission\n";

static int is_identifier(const char *s)
{
    size_t i;
    if (s == NULL || s[0] == '\0' || (s[0] >= '0' && s[0] <= '9')) {
        return 0;
    }
    for (i = 0; s[i] != '\0'; ++i) {
        char c = s[i];
        if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
              c == '_')) {
            return 0;
        }
    }
    return i < 128;
}

/* A scalar initialiser that reads back as exactly v. Float: MARV_RI(%.9g) (9 significant
 * digits are enough for any float; a ".0" when the text would be an integer; MARV_RI pastes
 * the "f"). Fixed point (a generator built with MARV_FIXED, as the image): {q}, the Q16.16
 * integer itself. */
static void put_real(FILE *f, marv_real v)
{
#if MARV_FIXED
    /* the Q16.16 integer itself: exact (a decimal text would round again) */
    fprintf(f, "{%ld}", (long)v.q);
#else
    char b[48];
    (void)snprintf(b, sizeof(b), "%.9g", marv_to_double(v));
    if (strpbrk(b, ".eEn") == NULL) {
        const size_t n = strlen(b);
        if (n + 3u <= sizeof(b)) {
            memcpy(b + n, ".0", 3u); /* with its NUL */
        }
    }
    fprintf(f, "MARV_RI(%s)", b);
#endif
}

/* {a, b, ...}, eight to a line */
static void put_reals(FILE *f, const marv_real *v, int n)
{
    int i;
    fputc('{', f);
    for (i = 0; i < n; ++i) {
        if (i > 0) {
            fputs(i % 8 == 0 ? ",\n                " : ", ", f);
        }
        put_real(f, v[i]);
    }
    fputc('}', f);
}

static void put_ints(FILE *f, const int32_t *v, int n)
{
    int i;
    fputc('{', f);
    for (i = 0; i < n; ++i) {
        fprintf(f, "%s%ld", i > 0 ? ", " : "", (long)v[i]);
    }
    fputc('}', f);
}

static const char *path_type_c(marv_path_type t)
{
    switch (t) {
    case MARV_PATH_NONE: return "MARV_PATH_NONE";
    case MARV_PATH_LEMNISCATE: return "MARV_PATH_LEMNISCATE";
    case MARV_PATH_CIRCLE: return "MARV_PATH_CIRCLE";
    case MARV_PATH_LINE: return "MARV_PATH_LINE";
    case MARV_PATH_POLYLINE: return "MARV_PATH_POLYLINE";
    default: return NULL;
    }
}

static const char *drive_c(marv_drive d)
{
    switch (d) {
    case MARV_DRIVE_AUTO: return "MARV_DRIVE_AUTO";
    case MARV_DRIVE_REVERSE: return "MARV_DRIVE_REVERSE";
    case MARV_DRIVE_FORWARD: return "MARV_DRIVE_FORWARD";
    default: return NULL;
    }
}

static const char *method_c(marv_gains_method m)
{
    switch (m) {
    case MARV_GAINS_FIXED: return "MARV_GAINS_FIXED";
    case MARV_GAINS_PAPER: return "MARV_GAINS_PAPER";
    default: return NULL;
    }
}

static const char *unit_c(marv_gains_unit_mode u)
{
    switch (u) {
    case MARV_GAINS_UNIT_DEG: return "MARV_GAINS_UNIT_DEG";
    case MARV_GAINS_UNIT_RAD: return "MARV_GAINS_UNIT_RAD";
    default: return NULL;
    }
}

static const char *sign_c(marv_gains_sign_mode s)
{
    switch (s) {
    case MARV_GAINS_SIGN_ABS: return "MARV_GAINS_SIGN_ABS";
    case MARV_GAINS_SIGN_POSITIVE: return "MARV_GAINS_SIGN_POSITIVE";
    default: return NULL;
    }
}

static const char *update_c(marv_gains_update_mode u)
{
    switch (u) {
    case MARV_GAINS_UPDATE_NOMINAL: return "MARV_GAINS_UPDATE_NOMINAL";
    case MARV_GAINS_UPDATE_COMPOUND: return "MARV_GAINS_UPDATE_COMPOUND";
    default: return NULL;
    }
}

static const char *input_c(marv_gain_input i)
{
    switch (i) {
    case MARV_GAIN_INPUT_KINEMATIC: return "MARV_GAIN_INPUT_KINEMATIC";
    case MARV_GAIN_INPUT_COMMAND: return "MARV_GAIN_INPUT_COMMAND";
    default: return NULL;
    }
}

static const char *saturation_c(marv_saturation_mode s)
{
    switch (s) {
    case MARV_SAT_CURVATURE: return "MARV_SAT_CURVATURE";
    case MARV_SAT_OFF: return "MARV_SAT_OFF";
    default: return NULL;
    }
}

/* An enum by name (a checked mission has only known values), else its number. */
static void put_enum(FILE *f, const char *name, int value)
{
    if (name != NULL) {
        fputs(name, f);
    } else {
        fprintf(f, "%d", value);
    }
}

/* Text inside a C comment: no "*" "/" pair, no line breaks. */
static void put_comment_text(FILE *f, const char *s)
{
    for (; *s != '\0'; ++s) {
        if (*s == '\n' || *s == '\r') {
            fputc(' ', f);
        } else if (s[0] == '*' && s[1] == '/') {
            fputs("* ", f);
        } else {
            fputc(*s, f);
        }
    }
}

static void write_source(FILE *f, const marv_mission_params *p, const char *symbol,
                         const char *file, const char *case_name)
{
    const int np = MARV_MISSION_MAX_POINTS, ne = MARV_MAX_TRAILERS + 1;
    fputs("/* Generated by marv_mission_gen: do not edit (change the mission file, generate again).\n"
          " * mission file: ", f);
    put_comment_text(f, file);
    fputs("\n * case: ", f);
    put_comment_text(f, case_name);
    fputs(" */\n", f);
    fputs("#include \"marv/marv_mission.h\"\n\n", f);
    fprintf(f, "extern const marv_mission_params %s;\n\n", symbol);
    fprintf(f, "const marv_mission_params %s = {\n", symbol);
    fputs("    .path =\n        {\n            .type = ", f);
    put_enum(f, path_type_c(p->path.type), (int)p->path.type);
    fputs(",\n            .a_m = ", f);
    put_real(f, p->path.a_m);
    fputs(",\n            .r_m = ", f);
    put_real(f, p->path.r_m);
    fputs(",\n            .x0_m = ", f);
    put_real(f, p->path.x0_m);
    fputs(",\n            .y0_m = ", f);
    put_real(f, p->path.y0_m);
    fputs(",\n            .heading_rad = ", f);
    put_real(f, p->path.heading_rad);
    fprintf(f, ",\n            .n_points = %luu,\n            .x_m = ",
            (unsigned long)p->path.n_points);
    put_reals(f, p->path.x_m, np);
    fputs(",\n            .y_m = ", f);
    put_reals(f, p->path.y_m, np);
    fputs(",\n        },\n    .speed_mps = ", f);
    put_real(f, p->speed_mps);
    fputs(",\n    .drive = ", f);
    put_enum(f, drive_c(p->drive), (int)p->drive);
    fputs(",\n    .duration_s = ", f);
    put_real(f, p->duration_s);
    fprintf(f, ",\n    .chain =\n        {\n            .n_trailers = %d,\n            .L = ",
            p->chain.n_trailers);
    put_reals(f, p->chain.L, MARV_MAX_TRAILERS + 1);
    fputs(",\n            .Lh = ", f);
    put_reals(f, p->chain.Lh, MARV_MAX_TRAILERS);
    fputs(",\n            .b = ", f);
    put_real(f, p->chain.b);
    fputs(",\n            .track_m = ", f);
    put_real(f, p->chain.track_m);
    fputs(",\n            .wheel_radius_m = ", f);
    put_real(f, p->chain.wheel_radius_m);
    fputs(",\n        },\n    .theta = ", f);
    put_reals(f, p->theta, 6);
    fprintf(f, ",\n    .calib =\n        {\n            .wheel_ticks_per_rev = %luu,\n"
               "            .hitch_counts_per_rev = %luu,\n            .hitch_offset_rad = ",
            (unsigned long)p->calib.wheel_ticks_per_rev,
            (unsigned long)p->calib.hitch_counts_per_rev);
    put_reals(f, p->calib.hitch_offset_rad, ne);
    fputs(",\n            .hitch_sign = ", f);
    put_ints(f, p->calib.hitch_sign, ne);
    fputs(",\n        },\n    .gains =\n        {\n            .K1 = ", f);
    put_real(f, p->gains.K1);
    fputs(",\n            .K2 = ", f);
    put_real(f, p->gains.K2);
    fputs(",\n            .ku = ", f);
    put_real(f, p->gains.ku);
    fputs(",\n            .kw = ", f);
    put_real(f, p->gains.kw);
    fputs(",\n            .lambda_K1 = ", f);
    put_real(f, p->gains.lambda_K1);
    fputs(",\n            .lambda_ku = ", f);
    put_real(f, p->gains.lambda_ku);
    fputs(",\n            .lambda_kw = ", f);
    put_real(f, p->gains.lambda_kw);
    fputs(",\n            .method = ", f);
    put_enum(f, method_c(p->gains.method), (int)p->gains.method);
    fputs(",\n            .unit = ", f);
    put_enum(f, unit_c(p->gains.unit), (int)p->gains.unit);
    fputs(",\n            .sign = ", f);
    put_enum(f, sign_c(p->gains.sign), (int)p->gains.sign);
    fputs(",\n            .update = ", f);
    put_enum(f, update_c(p->gains.update), (int)p->gains.update);
    fputs(",\n            .input = ", f);
    put_enum(f, input_c(p->gains.input), (int)p->gains.input);
    fputs(",\n            .law = ", f);
    put_enum(f, p->gains.law == MARV_LAW_BEST ? "MARV_LAW_BEST" : "MARV_LAW_PAPER",
             (int)p->gains.law);
    fprintf(f, ",\n            .best_disabled = 0x%03lxu", (unsigned long)p->gains.best_disabled);
    fprintf(f, ",\n        },\n    .limits =\n        {\n            .u_enabled = %ld,\n"
               "            .u_max_mps = ",
            (long)p->limits.u_enabled);
    put_real(f, p->limits.u_max_mps);
    fprintf(f, ",\n            .w_enabled = %ld,\n            .w_max_rps = ",
            (long)p->limits.w_enabled);
    put_real(f, p->limits.w_max_rps);
    fputs(",\n            .saturation = ", f);
    put_enum(f, saturation_c(p->limits.saturation), (int)p->limits.saturation);
    fputs(",\n            .jackknife_rad = ", f);
    put_real(f, p->limits.jackknife_rad);
    fprintf(f, ",\n        },\n    .period_ms = %luu,\n    .start =\n        {\n"
               "            .x_m = ",
            (unsigned long)p->period_ms);
    put_real(f, p->start.x_m);
    fputs(",\n            .y_m = ", f);
    put_real(f, p->start.y_m);
    fputs(",\n            .psi_N_rad = ", f);
    put_real(f, p->start.psi_N_rad);
    fputs(",\n            .gamma_rad = ", f);
    put_reals(f, p->start.gamma_rad, ne);
    fputs(",\n        },\n};\n", f);
}

int main(int argc, char **argv)
{
    const char *file = NULL, *case_name = NULL, *out = NULL, *symbol = "marv_mission_data";
    const char *method = NULL;
    int no_ablation = 0, memory = 0;
    static unsigned char arena_buf[MARV_MISSION_ARENA_BYTES]; /* the loader's only memory */
    marv_arena arena;
    static marv_mission m;
    marv_mission_params p;
    char err[1024];
    FILE *f;
    int i, rc;

    for (i = 1; i < argc; ++i) {
        const char *a = argv[i];
        int has_val = i + 1 < argc;
        if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
            fputs(usage, stdout);
            return 0;
        } else if (strcmp(a, "--case") == 0 && has_val) {
            case_name = argv[++i];
        } else if (strcmp(a, "--method") == 0 && has_val) {
            method = argv[++i];
        } else if (strcmp(a, "--out") == 0 && has_val) {
            out = argv[++i];
        } else if (strcmp(a, "--name") == 0 && has_val) {
            symbol = argv[++i];
        } else if (strcmp(a, "--no-ablation") == 0) {
            no_ablation = 1;
        } else if (strcmp(a, "--memory") == 0) {
            memory = 1;
        } else if (a[0] == '-' && a[1] != '\0') {
            fprintf(stderr, "marv_mission_gen: unknown option or missing value: %s\n%s", a, usage);
            return 2;
        } else if (file == NULL) {
            file = a;
        } else {
            fprintf(stderr, "marv_mission_gen: more than one mission file given ('%s')\n", a);
            return 2;
        }
    }
    if (file == NULL || out == NULL) {
        fprintf(stderr, "marv_mission_gen: %s is required\n%s",
                file == NULL ? "a mission file" : "--out FILE.c", usage);
        return 2;
    }
    if (!is_identifier(symbol)) {
        fprintf(stderr, "marv_mission_gen: --name: not a C identifier: '%s'\n", symbol);
        return 2;
    }
    marv_arena_init(&arena, arena_buf, sizeof(arena_buf));
    rc = marv_mission_load_file(file, case_name, &arena, &m, err, sizeof(err));
    if (memory) {
        fprintf(stderr, "marv_mission_gen: %s: loader memory: high-water %lu of %lu bytes\n",
                file, (unsigned long)arena.high_water, (unsigned long)arena.cap);
    }
    if (rc != 0) {
        fprintf(stderr, "%s\n", err);
        return 2;
    }
    if (method != NULL && marv_mission_apply_method(&m, method) != 0) {
        fprintf(stderr, "marv_mission_gen: --method: unknown method '%s'\n", method);
        return 2;
    }
    if (marv_mission_core_check(&m, file, NULL, err, sizeof(err)) != 0) {
        fprintf(stderr, "%s\n", err);
        return 2;
    }
    if (marv_mission_to_params(&m, &p) != 0) {
        fprintf(stderr, "marv_mission_gen: internal: conversion failed\n");
        return 2;
    }
    if (no_ablation && p.gains.best_disabled != 0u) {
        fprintf(stderr, "marv_mission_gen: %s: method: the ablation's best_no_<part> methods "
                        "exist only in builds with MARV_BEST_ABLATION=ON (the host; the "
                        "Cortex-M builds leave them out for the flash budget): use best\n",
                file);
        return 2;
    }
    f = fopen(out, "w");
    if (f == NULL) {
        fprintf(stderr, "marv_mission_gen: cannot write %s: %s\n", out, strerror(errno));
        return 1;
    }
    write_source(f, &p, symbol, file, m.name);
    if (ferror(f) != 0 || fclose(f) != 0) {
        fprintf(stderr, "marv_mission_gen: writing %s failed\n", out);
        (void)remove(out);
        return 1;
    }
    return 0;
}
