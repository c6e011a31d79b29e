/* Mission files: JSON -> marv_mission, checks, canonical JSON, -> marv_mission_params.
 * See marv_mission/mission.h. */
#include "marv_mission/mission.h"

#include "marv/marv_math.h"

#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#define HITCH_RES_MAX 16777216.0 /* 2^24 */
#define DEG2RAD (3.14159265358979323846 / 180.0)
#define COUNT_OF(a) (sizeof(a) / sizeof((a)[0]))

const double marv_mission_theta_eq13[6] = {0.23882, 0.23938, 0.0038418, 0.9435, -0.007849,
                                           0.92249};

/* ------------------------------------------------------------------------------------------ */
/* Method table: one row per accepted "method" value. Extend here (and in the enum).          */

/* a row of the ablation: best with one part (MARV_BEST_OFF_*) switched off */
#define BEST_WITHOUT(part, PART, text)                                                        \
    {"best_no_" part, MARV_MISSION_METHOD_BEST_NO_##PART, 0, MARV_LAW_BEST, MARV_GAINS_UNIT_DEG, \
     MARV_GAINS_SIGN_ABS, MARV_GAINS_UPDATE_NOMINAL, 0u, MARV_BEST_OFF_##PART,                  \
     "ablation of best: " text}

static const marv_mission_method_info method_table[] = {
    {"fixed", MARV_MISSION_METHOD_FIXED, 0, MARV_LAW_PAPER, MARV_GAINS_UNIT_DEG, MARV_GAINS_SIGN_ABS,
     MARV_GAINS_UPDATE_NOMINAL, 0u, 0u, "no gain adjustment (constant K1, ku, kw)"},
    {"paper", MARV_MISSION_METHOD_PAPER, 1, MARV_LAW_PAPER, MARV_GAINS_UNIT_DEG, MARV_GAINS_SIGN_ABS,
     MARV_GAINS_UPDATE_NOMINAL, 0u, 0u,
     "eqs. 26-28: K = K_nominal / (1 + lambda |w0_ref|), w0_ref in deg/s"},
    {"paper_rad", MARV_MISSION_METHOD_PAPER_RAD, 1, MARV_LAW_PAPER, MARV_GAINS_UNIT_RAD, MARV_GAINS_SIGN_ABS,
     MARV_GAINS_UPDATE_NOMINAL, MARV_MISSION_PIN_UNIT, 0u, "eqs. 26-28 with w0_ref in rad/s"},
    {"paper_compound", MARV_MISSION_METHOD_PAPER_COMPOUND, 1, MARV_LAW_PAPER, MARV_GAINS_UNIT_DEG,
     MARV_GAINS_SIGN_ABS, MARV_GAINS_UPDATE_COMPOUND, MARV_MISSION_PIN_UPDATE, 0u,
     "eqs. 26-28 read literally: K = K_previous / (1 + lambda |w0_ref|) every update"},
    {"best", MARV_MISSION_METHOD_BEST, 0, MARV_LAW_BEST, MARV_GAINS_UNIT_DEG, MARV_GAINS_SIGN_ABS,
     MARV_GAINS_UPDATE_NOMINAL, 0u, 0u,
     "ours: path following in reverse with a schedule on the margin to jackknife (curvature, "
     "speed) and a forward recovery; the recommended method"},
    BEST_WITHOUT("schedule", SCHEDULE, "the margin does not cut the curvature correction"),
    BEST_WITHOUT("speed", SPEED, "the margin does not slow the chain"),
    BEST_WITHOUT("predict", PREDICT, "the margin from the hitch angles now, no prediction"),
    BEST_WITHOUT("share", SHARE, "no reversing-share term in the margin"),
    BEST_WITHOUT("recovery", RECOVERY, "no forward recovery"),
    BEST_WITHOUT("cap", CAP, "no steady-turn curvature cap"),
    BEST_WITHOUT("rate", RATE, "no curvature rate limit"),
    BEST_WITHOUT("blend", BLEND, "no point law near the path"),
    BEST_WITHOUT("gain_scale", GAIN_SCALE, "gains not scaled with v_ref / v"),
    BEST_WITHOUT("drive", DRIVE, "no slowing for the drive's limits"),
    BEST_WITHOUT("point_dir", POINT_DIR, "no point-direction term on curves"),
};

#define METHOD_COUNT COUNT_OF(method_table)

const marv_mission_method_info *marv_mission_method_table(size_t *n)
{
    if (n != NULL) {
        *n = METHOD_COUNT;
    }
    return method_table;
}

const marv_mission_method_info *marv_mission_method_find(const char *name)
{
    size_t i;
    if (name == NULL) {
        return NULL;
    }
    for (i = 0; i < METHOD_COUNT; ++i) {
        if (strcmp(method_table[i].name, name) == 0) {
            return &method_table[i];
        }
    }
    return NULL;
}

const marv_mission_method_info *marv_mission_method_info_get(marv_mission_method id)
{
    size_t i;
    for (i = 0; i < METHOD_COUNT; ++i) {
        if (method_table[i].id == id) {
            return &method_table[i];
        }
    }
    return NULL;
}

/* ------------------------------------------------------------------------------------------ */
/* Names                                                                                      */

/* indexed by marv_path_type - 1 */
static const char *const path_type_names[] = {"lemniscate", "circle", "line", "polyline"};
static const marv_path_type path_types[] = {MARV_PATH_LEMNISCATE, MARV_PATH_CIRCLE,
                                            MARV_PATH_LINE, MARV_PATH_POLYLINE};
/* the file's names and the core's values */
static const char *const saturation_names[] = {"drive", "curvature"};
static const marv_saturation_mode saturation_modes[] = {MARV_SAT_OFF, MARV_SAT_CURVATURE};
static const char *const drive_names[] = {"reverse", "forward"};
static const marv_drive drives[] = {MARV_DRIVE_REVERSE, MARV_DRIVE_FORWARD};
/* indexed by the core enums' values (0, 1) */
static const char *const unit_names[] = {"deg", "rad"};
static const char *const sign_names[] = {"abs", "positive"};
static const char *const update_names[] = {"nominal", "compound"};
static const char *const input_names[] = {"kinematic", "command"};

const char *marv_mission_path_type_name(marv_path_type t)
{
    size_t i;
    for (i = 0; i < COUNT_OF(path_types); ++i) {
        if (path_types[i] == t) {
            return path_type_names[i];
        }
    }
    return "unknown";
}

const char *marv_mission_saturation_name(marv_saturation_mode s)
{
    size_t i;
    for (i = 0; i < COUNT_OF(saturation_modes); ++i) {
        if (saturation_modes[i] == s) {
            return saturation_names[i];
        }
    }
    return "unknown";
}

const char *marv_mission_drive_name(marv_drive d)
{
    size_t i;
    if (d == MARV_DRIVE_AUTO) {
        return "auto";
    }
    for (i = 0; i < COUNT_OF(drives); ++i) {
        if (drives[i] == d) {
            return drive_names[i];
        }
    }
    return "unknown";
}

static const char *name_at(const char *const *names, size_t count, int v)
{
    return (v >= 0 && (size_t)v < count) ? names[v] : "unknown";
}

/* ------------------------------------------------------------------------------------------ */
/* Defaults                                                                                   */

void marv_mission_vehicle_default(marv_mission_vehicle *v, int n)
{
    int i;
    if (v == NULL) {
        return;
    }
    if (n < 1) {
        n = 1;
    }
    if (n > MARV_MISSION_MAX_TRAILERS) {
        n = MARV_MISSION_MAX_TRAILERS;
    }
    memset(v, 0, sizeof(*v));
    v->n_trailers = n;
    for (i = 1; i <= n; ++i) {
        v->L[i] = 0.455;
    }
    v->Lh[0] = 0.30;
    for (i = 1; i < n; ++i) {
        v->Lh[i] = 0.28;
    }
    v->b_m = 0.20;
    v->track_m = 0.33;
    v->wheel_radius_m = 0.0975;
    for (i = 0; i < 6; ++i) {
        v->model_theta[i] = marv_mission_theta_eq13[i];
    }
}

static void gains_for_method(marv_mission_gains_spec *g, marv_mission_method id)
{
    const marv_mission_method_info *mi = marv_mission_method_info_get(id);
    if (mi != NULL) {
        g->gain_unit = mi->unit;
        g->gain_sign = mi->sign;
        g->gain_update = mi->update;
    }
}

void marv_mission_default(marv_mission *m)
{
    int i;
    if (m == NULL) {
        return;
    }
    memset(m, 0, sizeof(*m));
    m->path.type = MARV_PATH_LEMNISCATE;
    m->drive = MARV_DRIVE_AUTO;
    m->method = MARV_MISSION_METHOD_PAPER;
    m->limits.u_enabled = 1;
    m->limits.u_mps = 0.75;
    m->limits.w_enabled = 1;
    m->limits.w_dps = 100.0;
    m->limits.jackknife_deg = MARV_MISSION_JACKKNIFE_DEFAULT_DEG;
    marv_mission_vehicle_default(&m->vehicle, 2);
    m->gains.K1 = 0.8;
    m->gains.K2 = 0.8;
    m->gains.ku = 4.0;
    m->gains.kw = 4.0;
    m->gains.lambda_K1 = 0.015;
    m->gains.lambda_ku = 0.2;
    m->gains.lambda_kw = 0.1;
    m->gains.gain_input = MARV_GAIN_INPUT_KINEMATIC;
    gains_for_method(&m->gains, m->method);
    m->control_dt_s = 0.1;
    m->saturation = MARV_SAT_OFF;
    m->encoders.wheel_ticks_per_rev = 76600u; /* 500 lines x 4 x 38.3 (Pioneer 3-DX) */
    m->encoders.hitch_counts_per_rev = 4096u; /* 12-bit absolute encoders */
    for (i = 0; i < MARV_MISSION_MAX_ELEMENTS; ++i) {
        m->encoders.hitch_sign[i] = 1;
    }
}

int marv_mission_apply_method(marv_mission *m, const char *name)
{
    const marv_mission_method_info *mi = marv_mission_method_find(name);
    if (m == NULL || mi == NULL) {
        return -1;
    }
    m->method = mi->id;
    gains_for_method(&m->gains, mi->id);
    return 0;
}

/* ------------------------------------------------------------------------------------------ */
/* Parsing                                                                                    */

/* The keys of each section (mission keys and, marked, the simulator-only keys the scenario
 * parser reads: accepted here and skipped). The order is the order listed in messages. */
static const char *const top_keys[] = {
    "name",     "path",   "speed_mps",  "drive", "duration_s", "initial",
    "method",   "sensors" /* sim */,    "limits", "seed" /* sim */, "vehicle", "gains",
    "sim",      "saturation", "jackknife_deg" /* sim, and the default of limits.jackknife_deg */,
    "noise" /* sim */, "encoders", "faults" /* sim: docs/faults.md */};
static const char *const vehicle_keys[] = {"n_trailers", "L0_m",          "L_m",
                                           "Lh_m",       "b_m",           "track_m",
                                           "wheel_radius_m", "theta" /* sim */, "model_theta"};
static const char *const sim_keys[] = {"rk4_dt_s" /* sim */, "control_dt_s"};
static const char *const limits_keys[] = {"u_mps", "w_dps", "jackknife_deg"};
static const char *const gains_keys[] = {"K1",        "K2",        "ku",        "kw",
                                         "lambda_K1", "lambda_ku", "lambda_kw", "gain_unit",
                                         "gain_sign", "gain_update", "gain_input"};
static const char *const encoder_keys[] = {"wheel_ticks_per_rev", "hitch_counts_per_rev",
                                           "hitch_offset_deg", "hitch_sign"};
/* "noise" is simulator-only as a whole: its keys are checked here, its value read there */
static const char *const noise_keys[] = {"hitch_counts_std"};

static const char *tname(const marv_json_value *v) { return marv_json_type_name(v->type); }

static int parse_vehicle(marv_mission_reader *c, const marv_json_value *v,
                         marv_mission_vehicle *veh)
{
    double d = 0.0;
    double tmp[MARV_MISSION_MAX_ELEMENTS];
    int n = 2, i, rc;
    if (marv_mission_rd_need_object(c, v) != 0 ||
        marv_mission_rd_check_keys(c, v, vehicle_keys, COUNT_OF(vehicle_keys)) != 0) {
        return -1;
    }
    rc = marv_mission_rd_integer(c, v, "n_trailers", 1.0, (double)MARV_MISSION_MAX_TRAILERS, &d);
    if (rc < 0) {
        return -1;
    }
    if (rc > 0) {
        n = (int)d;
    }
    marv_mission_vehicle_default(veh, n);
    if (marv_mission_rd_number(c, v, "L0_m", 0, &veh->Lh[0]) < 0) {
        return -1;
    }
    rc = marv_mission_rd_number_array(c, v, "L_m", (size_t)n, "n_trailers", tmp);
    if (rc < 0) {
        return -1;
    }
    if (rc > 0) {
        for (i = 1; i <= n; ++i) {
            veh->L[i] = tmp[i - 1];
        }
    }
    rc = marv_mission_rd_number_array(c, v, "Lh_m", (size_t)(n - 1), "n_trailers - 1", tmp);
    if (rc < 0) {
        return -1;
    }
    if (rc > 0) {
        for (i = 1; i < n; ++i) {
            veh->Lh[i] = tmp[i - 1];
        }
    }
    if (marv_mission_rd_number(c, v, "b_m", 0, &veh->b_m) < 0 ||
        marv_mission_rd_number(c, v, "track_m", 0, &veh->track_m) < 0 ||
        marv_mission_rd_number(c, v, "wheel_radius_m", 0, &veh->wheel_radius_m) < 0 ||
        marv_mission_rd_number_array(c, v, "model_theta", 6, "6", veh->model_theta) < 0) {
        return -1;
    }
    return 0;
}

static int parse_path(marv_mission_reader *c, const marv_json_value *v, marv_mission_path_spec *p)
{
    static const char *const k_lem[] = {"type", "a_m"};
    static const char *const k_circ[] = {"type", "r_m"};
    static const char *const k_line[] = {"type", "x0_m", "y0_m", "heading_deg"};
    static const char *const k_poly[] = {"type", "points"};
    int type = 0, rc;
    if (marv_mission_rd_need_object(c, v) != 0) {
        return -1;
    }
    rc = marv_mission_rd_enum(c, v, "type", path_type_names, COUNT_OF(path_type_names), &type);
    if (rc < 0) {
        return -1;
    }
    if (rc == 0) {
        return marv_mission_rd_fail(c, "type", "missing required key");
    }
    memset(p, 0, sizeof(*p));
    p->type = path_types[type];
    switch (p->type) {
    case MARV_PATH_LEMNISCATE:
        if (marv_mission_rd_check_keys(c, v, k_lem, COUNT_OF(k_lem)) != 0 ||
            marv_mission_rd_number(c, v, "a_m", 1, &p->a_m) < 0) {
            return -1;
        }
        break;
    case MARV_PATH_CIRCLE:
        if (marv_mission_rd_check_keys(c, v, k_circ, COUNT_OF(k_circ)) != 0 ||
            marv_mission_rd_number(c, v, "r_m", 1, &p->r_m) < 0) {
            return -1;
        }
        break;
    case MARV_PATH_LINE:
        if (marv_mission_rd_check_keys(c, v, k_line, COUNT_OF(k_line)) != 0 ||
            marv_mission_rd_number(c, v, "x0_m", 1, &p->x0_m) < 0 ||
            marv_mission_rd_number(c, v, "y0_m", 1, &p->y0_m) < 0 ||
            marv_mission_rd_number(c, v, "heading_deg", 1, &p->heading_deg) < 0) {
            return -1;
        }
        break;
    case MARV_PATH_POLYLINE: {
        const marv_json_value *pts = NULL;
        size_t i, s;
        if (marv_mission_rd_check_keys(c, v, k_poly, COUNT_OF(k_poly)) != 0 ||
            marv_mission_rd_member(c, v, "points", 1, &pts) < 0) {
            return -1;
        }
        s = marv_mission_rd_push_key(c, "points");
        if (pts->type != MARV_JSON_ARRAY) {
            marv_mission_rd_error(c, "must be an array of [x, y] points (got %s)", tname(pts));
            return -1;
        }
        if (pts->u.array.count < MARV_MISSION_POLYLINE_MIN ||
            pts->u.array.count > MARV_MISSION_POLYLINE_MAX) {
            marv_mission_rd_error(c, "must have %d..%d points (got %lu)",
                                  MARV_MISSION_POLYLINE_MIN, MARV_MISSION_POLYLINE_MAX,
                                  (unsigned long)pts->u.array.count);
            return -1;
        }
        for (i = 0; i < pts->u.array.count; ++i) {
            const marv_json_value *pt = pts->u.array.items[i];
            size_t j, s2 = marv_mission_rd_push_index(c, i);
            if (pt->type != MARV_JSON_ARRAY || pt->u.array.count != 2) {
                marv_mission_rd_error(c, "must be an array of 2 numbers [x, y]");
                return -1;
            }
            for (j = 0; j < 2; ++j) {
                const marv_json_value *e = pt->u.array.items[j];
                if (e->type != MARV_JSON_NUMBER) {
                    marv_mission_rd_push_index(c, j);
                    marv_mission_rd_error(c, "must be a number (got %s)", tname(e));
                    return -1;
                }
                p->points[i][j] = e->u.number;
            }
            marv_mission_rd_pop(c, s2);
        }
        p->n_points = (int)pts->u.array.count;
        marv_mission_rd_pop(c, s);
        break;
    }
    default:
        return -1;
    }
    return 0;
}

/* "gammaK_deg" with K >= 1 written without leading zeros: returns K, else 0. */
static int gamma_key_index(const char *key, size_t len)
{
    size_t i;
    int k = 0;
    if (len < 10 || memcmp(key, "gamma", 5) != 0 || memcmp(key + len - 4, "_deg", 4) != 0) {
        return 0;
    }
    if (key[5] == '0') {
        return 0;
    }
    for (i = 5; i < len - 4; ++i) {
        if (key[i] < '0' || key[i] > '9' || k > 100000) {
            return 0;
        }
        k = k * 10 + (key[i] - '0');
    }
    return k;
}

static int parse_initial(marv_mission_reader *c, const marv_json_value *v, int n, marv_mission *m)
{
    size_t i;
    if (marv_mission_rd_need_object(c, v) != 0) {
        return -1;
    }
    for (i = 0; i < v->u.object.count; ++i) {
        const marv_json_member *mb = &v->u.object.members[i];
        int k = gamma_key_index(mb->key, mb->key_len);
        if (k > 0) {
            size_t s = marv_mission_rd_push_keyn(c, mb->key, mb->key_len);
            if (k > n) {
                marv_mission_rd_error(c, "hitch %d does not exist (vehicle.n_trailers = %d)", k,
                                      n);
                return -1;
            }
            if (mb->value->type != MARV_JSON_NUMBER) {
                marv_mission_rd_error(c, "must be a number (got %s)", tname(mb->value));
                return -1;
            }
            m->initial.gamma_deg[k] = mb->value->u.number;
            marv_mission_rd_pop(c, s);
        } else if (!(mb->key_len == 3 && memcmp(mb->key, "x_m", 3) == 0) &&
                   !(mb->key_len == 3 && memcmp(mb->key, "y_m", 3) == 0) &&
                   !(mb->key_len == 11 && memcmp(mb->key, "heading_deg", 11) == 0)) {
            marv_mission_rd_push_keyn(c, mb->key, mb->key_len);
            marv_mission_rd_error(c, "unknown key (expected one of: x_m, y_m, heading_deg, "
                                     "gamma1_deg..gamma%d_deg)", n);
            return -1;
        }
    }
    if (marv_mission_rd_number(c, v, "x_m", 1, &m->initial.x_m) < 0 ||
        marv_mission_rd_number(c, v, "y_m", 1, &m->initial.y_m) < 0 ||
        marv_mission_rd_number(c, v, "heading_deg", 1, &m->initial.heading_deg) < 0) {
        return -1;
    }
    return 0;
}

static int parse_gains(marv_mission_reader *c, const marv_json_value *v, marv_mission_gains_spec *g)
{
    int e = 0, rc;
    if (marv_mission_rd_need_object(c, v) != 0 ||
        marv_mission_rd_check_keys(c, v, gains_keys, COUNT_OF(gains_keys)) != 0) {
        return -1;
    }
    if (marv_mission_rd_number(c, v, "K1", 0, &g->K1) < 0 ||
        marv_mission_rd_number(c, v, "K2", 0, &g->K2) < 0 ||
        marv_mission_rd_number(c, v, "ku", 0, &g->ku) < 0 ||
        marv_mission_rd_number(c, v, "kw", 0, &g->kw) < 0 ||
        marv_mission_rd_number(c, v, "lambda_K1", 0, &g->lambda_K1) < 0 ||
        marv_mission_rd_number(c, v, "lambda_ku", 0, &g->lambda_ku) < 0 ||
        marv_mission_rd_number(c, v, "lambda_kw", 0, &g->lambda_kw) < 0) {
        return -1;
    }
    rc = marv_mission_rd_enum(c, v, "gain_unit", unit_names, COUNT_OF(unit_names), &e);
    if (rc < 0) {
        return -1;
    }
    if (rc > 0) {
        g->gain_unit = e == 1 ? MARV_GAINS_UNIT_RAD : MARV_GAINS_UNIT_DEG;
    }
    rc = marv_mission_rd_enum(c, v, "gain_sign", sign_names, COUNT_OF(sign_names), &e);
    if (rc < 0) {
        return -1;
    }
    if (rc > 0) {
        g->gain_sign = e == 1 ? MARV_GAINS_SIGN_POSITIVE : MARV_GAINS_SIGN_ABS;
    }
    rc = marv_mission_rd_enum(c, v, "gain_update", update_names, COUNT_OF(update_names), &e);
    if (rc < 0) {
        return -1;
    }
    if (rc > 0) {
        g->gain_update = e == 1 ? MARV_GAINS_UPDATE_COMPOUND : MARV_GAINS_UPDATE_NOMINAL;
    }
    rc = marv_mission_rd_enum(c, v, "gain_input", input_names, COUNT_OF(input_names), &e);
    if (rc < 0) {
        return -1;
    }
    if (rc > 0) {
        g->gain_input = e == 1 ? MARV_GAIN_INPUT_COMMAND : MARV_GAIN_INPUT_KINEMATIC;
    }
    return 0;
}

static int section(marv_mission_reader *c, const marv_json_value *obj, const char *key,
                   const marv_json_value **out)
{
    return marv_mission_rd_member(c, obj, key, 0, out);
}

/* The range of a jackknife threshold (the top-level one and limits.jackknife_deg). */
static int jackknife_ok(double deg)
{
    return isfinite(deg) && deg > 0.0 && deg <= 180.0;
}

int marv_mission_parse_case(marv_mission_reader *c, const marv_json_value *v, marv_mission *m)
{
    const marv_json_value *sec = NULL, *str = NULL;
    size_t s;
    int rc, e = 0, jk_given = 0;

    marv_mission_default(m);
    if (marv_mission_rd_need_object(c, v) != 0 ||
        marv_mission_rd_check_keys(c, v, top_keys, COUNT_OF(top_keys)) != 0) {
        return -1;
    }
    /* name */
    if (marv_mission_rd_string(c, v, "name", 1, &str) < 0) {
        return -1;
    }
    if (str->u.string.len == 0 || str->u.string.len >= MARV_MISSION_NAME_MAX ||
        strlen(str->u.string.s) != str->u.string.len) {
        return marv_mission_rd_fail(c, "name", "must be 1..%d characters of [A-Za-z0-9_.+-]",
                                    MARV_MISSION_NAME_MAX - 1);
    }
    memcpy(m->name, str->u.string.s, str->u.string.len + 1);

    /* vehicle first: n_trailers shapes initial and encoders */
    rc = section(c, v, "vehicle", &sec);
    if (rc > 0) {
        s = marv_mission_rd_push_key(c, "vehicle");
        if (parse_vehicle(c, sec, &m->vehicle) != 0) {
            return -1;
        }
        marv_mission_rd_pop(c, s);
    }

    /* path */
    if (marv_mission_rd_member(c, v, "path", 1, &sec) < 0) {
        return -1;
    }
    s = marv_mission_rd_push_key(c, "path");
    if (parse_path(c, sec, &m->path) != 0) {
        return -1;
    }
    marv_mission_rd_pop(c, s);

    if (marv_mission_rd_number(c, v, "speed_mps", 1, &m->speed_mps) < 0) {
        return -1;
    }
    rc = marv_mission_rd_enum(c, v, "drive", drive_names, COUNT_OF(drive_names), &e);
    if (rc < 0) {
        return -1;
    }
    if (rc > 0) {
        m->drive = drives[e];
    }
    if (marv_mission_rd_number(c, v, "duration_s", 1, &m->duration_s) < 0) {
        return -1;
    }

    if (marv_mission_rd_member(c, v, "initial", 1, &sec) < 0) {
        return -1;
    }
    s = marv_mission_rd_push_key(c, "initial");
    if (parse_initial(c, sec, m->vehicle.n_trailers, m) != 0) {
        return -1;
    }
    marv_mission_rd_pop(c, s);

    /* method, then gains (whose gain_* default from the method) */
    rc = marv_mission_rd_string(c, v, "method", 0, &str);
    if (rc < 0) {
        return -1;
    }
    if (rc > 0) {
        const marv_mission_method_info *mi = marv_mission_method_find(str->u.string.s);
        if (mi == NULL || strlen(str->u.string.s) != str->u.string.len) {
            size_t i, k = 0;
            char list[200];
            const char *names[16];
            for (i = 0; i < METHOD_COUNT && k < COUNT_OF(names); ++i) {
                if (method_table[i].best_disabled == 0u) { /* the ablation rows: see below */
                    names[k++] = method_table[i].name;
                }
            }
            marv_mission_quoted_list(list, sizeof(list), names, k);
            return marv_mission_rd_fail(c, "method",
                                        "must be one of %s, or best_no_<part> of the ablation "
                                        "(docs/best.md) (got \"%.40s\")",
                                        list, str->u.string.s);
        }
        m->method = mi->id;
        gains_for_method(&m->gains, m->method);
    }
    rc = section(c, v, "gains", &sec);
    if (rc > 0) {
        s = marv_mission_rd_push_key(c, "gains");
        if (parse_gains(c, sec, &m->gains) != 0) {
            return -1;
        }
        marv_mission_rd_pop(c, s);
    }

    rc = section(c, v, "limits", &sec);
    if (rc > 0) {
        s = marv_mission_rd_push_key(c, "limits");
        if (marv_mission_rd_need_object(c, sec) != 0 ||
            marv_mission_rd_check_keys(c, sec, limits_keys, COUNT_OF(limits_keys)) != 0 ||
            marv_mission_rd_number_or_null(c, sec, "u_mps", &m->limits.u_mps,
                                           &m->limits.u_enabled) < 0 ||
            marv_mission_rd_number_or_null(c, sec, "w_dps", &m->limits.w_dps,
                                           &m->limits.w_enabled) < 0) {
            return -1;
        }
        jk_given = marv_mission_rd_number(c, sec, "jackknife_deg", 0, &m->limits.jackknife_deg);
        if (jk_given < 0) {
            return -1;
        }
        marv_mission_rd_pop(c, s);
    }
    if (!jk_given) {
        /* the supervisor's guard defaults to the plant's threshold (one key set both) */
        double top = MARV_MISSION_JACKKNIFE_DEFAULT_DEG;
        rc = marv_mission_rd_number(c, v, "jackknife_deg", 0, &top);
        if (rc < 0) {
            return -1;
        }
        if (rc > 0 && !jackknife_ok(top)) {
            return marv_mission_rd_fail(c, "jackknife_deg", "must be in (0, 180]");
        }
        m->limits.jackknife_deg = top;
    }

    rc = section(c, v, "sim", &sec);
    if (rc > 0) {
        s = marv_mission_rd_push_key(c, "sim");
        if (marv_mission_rd_need_object(c, sec) != 0 ||
            marv_mission_rd_check_keys(c, sec, sim_keys, COUNT_OF(sim_keys)) != 0 ||
            marv_mission_rd_number(c, sec, "control_dt_s", 0, &m->control_dt_s) < 0) {
            return -1;
        }
        marv_mission_rd_pop(c, s);
    }

    rc = section(c, v, "noise", &sec);
    if (rc > 0) {
        s = marv_mission_rd_push_key(c, "noise");
        if (marv_mission_rd_need_object(c, sec) != 0 ||
            marv_mission_rd_check_keys(c, sec, noise_keys, COUNT_OF(noise_keys)) != 0) {
            return -1;
        }
        marv_mission_rd_pop(c, s);
    }

    rc = marv_mission_rd_enum(c, v, "saturation", saturation_names, COUNT_OF(saturation_names),
                              &e);
    if (rc < 0) {
        return -1;
    }
    if (rc > 0) {
        m->saturation = saturation_modes[e];
    }

    rc = section(c, v, "encoders", &sec);
    if (rc > 0) {
        double d = 0.0, tmp[MARV_MISSION_MAX_ELEMENTS];
        int i, n = m->vehicle.n_trailers;
        s = marv_mission_rd_push_key(c, "encoders");
        if (marv_mission_rd_need_object(c, sec) != 0 ||
            marv_mission_rd_check_keys(c, sec, encoder_keys, COUNT_OF(encoder_keys)) != 0) {
            return -1;
        }
        rc = marv_mission_rd_integer(c, sec, "wheel_ticks_per_rev", 1.0, 4294967295.0, &d);
        if (rc < 0) {
            return -1;
        }
        if (rc > 0) {
            m->encoders.wheel_ticks_per_rev = (uint32_t)d;
        }
        rc = marv_mission_rd_integer(c, sec, "hitch_counts_per_rev", 2.0, HITCH_RES_MAX, &d);
        if (rc < 0) {
            return -1;
        }
        if (rc > 0) {
            m->encoders.hitch_counts_per_rev = (uint32_t)d;
        }
        rc = marv_mission_rd_number_array(c, sec, "hitch_offset_deg", (size_t)n,
                                          "vehicle.n_trailers", tmp);
        if (rc < 0) {
            return -1;
        }
        if (rc > 0) {
            for (i = 1; i <= n; ++i) {
                m->encoders.hitch_offset_deg[i] = tmp[i - 1];
            }
        }
        rc = marv_mission_rd_number_array(c, sec, "hitch_sign", (size_t)n, "vehicle.n_trailers",
                                          tmp);
        if (rc < 0) {
            return -1;
        }
        if (rc > 0) {
            for (i = 1; i <= n; ++i) {
                if (tmp[i - 1] != 1.0 && tmp[i - 1] != -1.0) {
                    char key[40];
                    (void)snprintf(key, sizeof(key), "hitch_sign[%d]", i - 1);
                    return marv_mission_rd_fail(c, key, "must be 1 or -1 (got %.17g)",
                                                tmp[i - 1]);
                }
                m->encoders.hitch_sign[i] = tmp[i - 1] > 0.0 ? 1 : -1;
            }
        }
        marv_mission_rd_pop(c, s);
    }
    return 0;
}

/* ------------------------------------------------------------------------------------------ */
/* Checks of a filled struct                                                                  */

static int finite_d(double v) { return isfinite(v) ? 1 : 0; }

static int name_ok(const char *name)
{
    size_t i, n = strlen(name);
    if (n == 0 || n >= MARV_MISSION_NAME_MAX) {
        return 0;
    }
    for (i = 0; i < n; ++i) {
        char ch = name[i];
        if (!((ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') ||
              ch == '_' || ch == '.' || ch == '+' || ch == '-')) {
            return 0;
        }
    }
    return 1;
}

static int check_pos(marv_mission_reader *c, const char *key, double v)
{
    if (!finite_d(v) || !(v > 0.0)) {
        return marv_mission_rd_fail(c, key, "must be > 0");
    }
    return 0;
}

static int check_nonneg(marv_mission_reader *c, const char *key, double v)
{
    if (!finite_d(v) || !(v >= 0.0)) {
        return marv_mission_rd_fail(c, key, "must be >= 0");
    }
    return 0;
}

static int check_finite(marv_mission_reader *c, const char *key, double v)
{
    if (!finite_d(v)) {
        return marv_mission_rd_fail(c, key, "must be a finite number");
    }
    return 0;
}

int marv_mission_check(marv_mission_reader *c, const marv_mission *m)
{
    char key[64];
    int i, n;
    const marv_mission_method_info *mi;
    if (m == NULL) {
        marv_mission_rd_error(c, "NULL mission");
        return -1;
    }
    if (!name_ok(m->name)) {
        return marv_mission_rd_fail(c, "name", "must be 1..%d characters of [A-Za-z0-9_.+-]",
                                    MARV_MISSION_NAME_MAX - 1);
    }
    switch (m->path.type) {
    case MARV_PATH_LEMNISCATE:
        if (check_pos(c, "path.a_m", m->path.a_m) != 0) {
            return -1;
        }
        break;
    case MARV_PATH_CIRCLE:
        if (check_pos(c, "path.r_m", m->path.r_m) != 0) {
            return -1;
        }
        break;
    case MARV_PATH_LINE:
        if (check_finite(c, "path.x0_m", m->path.x0_m) != 0 ||
            check_finite(c, "path.y0_m", m->path.y0_m) != 0 ||
            check_finite(c, "path.heading_deg", m->path.heading_deg) != 0) {
            return -1;
        }
        break;
    case MARV_PATH_POLYLINE:
        if (m->path.n_points < MARV_MISSION_POLYLINE_MIN ||
            m->path.n_points > MARV_MISSION_POLYLINE_MAX) {
            return marv_mission_rd_fail(c, "path.points", "must have %d..%d points (got %d)",
                                        MARV_MISSION_POLYLINE_MIN, MARV_MISSION_POLYLINE_MAX,
                                        m->path.n_points);
        }
        for (i = 0; i < m->path.n_points; ++i) {
            (void)snprintf(key, sizeof(key), "path.points[%d]", i);
            if (!finite_d(m->path.points[i][0]) || !finite_d(m->path.points[i][1])) {
                return marv_mission_rd_fail(c, key, "must be finite");
            }
            if (i > 0 && m->path.points[i][0] == m->path.points[i - 1][0] &&
                m->path.points[i][1] == m->path.points[i - 1][1]) {
                return marv_mission_rd_fail(c, key, "must differ from the previous point "
                                                    "(zero-length segment)");
            }
        }
        break;
    case MARV_PATH_NONE:
    default:
        return marv_mission_rd_fail(c, "path.type", "invalid path type");
    }
    if (!finite_d(m->speed_mps) || fabs(m->speed_mps) > MARV_MISSION_SPEED_MAX_MPS) {
        return marv_mission_rd_fail(c, "speed_mps", "must be within +-%.1f m/s",
                                    MARV_MISSION_SPEED_MAX_MPS);
    }
    if (m->drive != MARV_DRIVE_AUTO && m->drive != MARV_DRIVE_REVERSE &&
        m->drive != MARV_DRIVE_FORWARD) {
        return marv_mission_rd_fail(c, "drive", "invalid drive");
    }
    if (!finite_d(m->duration_s) || !(m->duration_s > 0.0)) {
        return marv_mission_rd_fail(c, "duration_s", "must be > 0");
    }
    if (m->duration_s > MARV_MISSION_DURATION_MAX_S) {
        return marv_mission_rd_fail(c, "duration_s", "must be <= %.0f s",
                                    MARV_MISSION_DURATION_MAX_S);
    }
    /* the jackknife guard first: the initial gammas are checked against it */
    if (!jackknife_ok(m->limits.jackknife_deg)) {
        return marv_mission_rd_fail(c, "limits.jackknife_deg", "must be in (0, 180]");
    }
    n = m->vehicle.n_trailers;
    if (n < 1 || n > MARV_MISSION_MAX_TRAILERS) {
        return marv_mission_rd_fail(c, "vehicle.n_trailers", "must be an integer in 1..%d",
                                    MARV_MISSION_MAX_TRAILERS);
    }
    if (check_finite(c, "initial.x_m", m->initial.x_m) != 0 ||
        check_finite(c, "initial.y_m", m->initial.y_m) != 0 ||
        check_finite(c, "initial.heading_deg", m->initial.heading_deg) != 0) {
        return -1;
    }
    for (i = 1; i <= n; ++i) {
        (void)snprintf(key, sizeof(key), "initial.gamma%d_deg", i);
        if (!finite_d(m->initial.gamma_deg[i]) ||
            !(fabs(m->initial.gamma_deg[i]) < m->limits.jackknife_deg)) {
            return marv_mission_rd_fail(c, key, "must be within +-%.17g deg (limits.jackknife_deg,"
                                                " the supervisor's guard; the chain would start "
                                                "jackknifed)", m->limits.jackknife_deg);
        }
    }
    mi = marv_mission_method_info_get(m->method);
    if (mi == NULL) {
        return marv_mission_rd_fail(c, "method", "invalid method id %d", (int)m->method);
    }
    if (m->limits.u_enabled && check_pos(c, "limits.u_mps", m->limits.u_mps) != 0) {
        return -1;
    }
    if (m->limits.w_enabled && check_pos(c, "limits.w_dps", m->limits.w_dps) != 0) {
        return -1;
    }
    /* vehicle */
    for (i = 1; i <= n; ++i) {
        (void)snprintf(key, sizeof(key), "vehicle.L_m[%d]", i - 1);
        if (check_pos(c, key, m->vehicle.L[i]) != 0) {
            return -1;
        }
    }
    if (check_nonneg(c, "vehicle.L0_m", m->vehicle.Lh[0]) != 0) {
        return -1;
    }
    for (i = 1; i < n; ++i) {
        (void)snprintf(key, sizeof(key), "vehicle.Lh_m[%d]", i - 1);
        if (check_nonneg(c, key, m->vehicle.Lh[i]) != 0) {
            return -1;
        }
    }
    if (check_nonneg(c, "vehicle.b_m", m->vehicle.b_m) != 0 ||
        check_pos(c, "vehicle.track_m", m->vehicle.track_m) != 0 ||
        check_pos(c, "vehicle.wheel_radius_m", m->vehicle.wheel_radius_m) != 0) {
        return -1;
    }
    for (i = 0; i < 6; ++i) {
        (void)snprintf(key, sizeof(key), "vehicle.model_theta[%d]", i);
        if (i < 2) {
            if (!finite_d(m->vehicle.model_theta[i]) || !(m->vehicle.model_theta[i] > 0.0)) {
                return marv_mission_rd_fail(c, key, "must be > 0 (theta%d divides eq. 12)", i + 1);
            }
        } else if (check_finite(c, key, m->vehicle.model_theta[i]) != 0) {
            return -1;
        }
    }
    /* gains */
    if (check_pos(c, "gains.K1", m->gains.K1) != 0 || check_pos(c, "gains.K2", m->gains.K2) != 0 ||
        check_pos(c, "gains.ku", m->gains.ku) != 0 || check_pos(c, "gains.kw", m->gains.kw) != 0 ||
        check_nonneg(c, "gains.lambda_K1", m->gains.lambda_K1) != 0 ||
        check_nonneg(c, "gains.lambda_ku", m->gains.lambda_ku) != 0 ||
        check_nonneg(c, "gains.lambda_kw", m->gains.lambda_kw) != 0) {
        return -1;
    }
    if (m->gains.gain_unit != MARV_GAINS_UNIT_DEG && m->gains.gain_unit != MARV_GAINS_UNIT_RAD) {
        return marv_mission_rd_fail(c, "gains.gain_unit", "invalid value");
    }
    if (m->gains.gain_sign != MARV_GAINS_SIGN_ABS &&
        m->gains.gain_sign != MARV_GAINS_SIGN_POSITIVE) {
        return marv_mission_rd_fail(c, "gains.gain_sign", "invalid value");
    }
    if (m->gains.gain_update != MARV_GAINS_UPDATE_NOMINAL &&
        m->gains.gain_update != MARV_GAINS_UPDATE_COMPOUND) {
        return marv_mission_rd_fail(c, "gains.gain_update", "invalid value");
    }
    if (m->gains.gain_input != MARV_GAIN_INPUT_KINEMATIC &&
        m->gains.gain_input != MARV_GAIN_INPUT_COMMAND) {
        return marv_mission_rd_fail(c, "gains.gain_input", "invalid value");
    }
    if ((mi->pinned & MARV_MISSION_PIN_UNIT) != 0u && m->gains.gain_unit != mi->unit) {
        return marv_mission_rd_fail(c, "gains.gain_unit", "method \"%s\" requires \"%s\"",
                                    mi->name, name_at(unit_names, COUNT_OF(unit_names),
                                                      (int)mi->unit));
    }
    if ((mi->pinned & MARV_MISSION_PIN_SIGN) != 0u && m->gains.gain_sign != mi->sign) {
        return marv_mission_rd_fail(c, "gains.gain_sign", "method \"%s\" requires \"%s\"",
                                    mi->name, name_at(sign_names, COUNT_OF(sign_names),
                                                      (int)mi->sign));
    }
    if ((mi->pinned & MARV_MISSION_PIN_UPDATE) != 0u && m->gains.gain_update != mi->update) {
        return marv_mission_rd_fail(c, "gains.gain_update", "method \"%s\" requires \"%s\"",
                                    mi->name, name_at(update_names, COUNT_OF(update_names),
                                                      (int)mi->update));
    }
    /* the control period: a whole number of milliseconds */
    if (!finite_d(m->control_dt_s) || !(m->control_dt_s > 0.0) || m->control_dt_s > 10.0) {
        return marv_mission_rd_fail(c, "sim.control_dt_s", "must be in (0, 10] s");
    }
    {
        double ms = m->control_dt_s * 1000.0;
        if (floor(ms + 0.5) < 1.0 || fabs(ms - floor(ms + 0.5)) > 1e-6) {
            return marv_mission_rd_fail(c, "sim.control_dt_s",
                                        "must be a whole number of milliseconds");
        }
    }
    if (m->saturation != MARV_SAT_OFF && m->saturation != MARV_SAT_CURVATURE) {
        return marv_mission_rd_fail(c, "saturation", "invalid value");
    }
    if (m->encoders.wheel_ticks_per_rev < 1u) {
        return marv_mission_rd_fail(c, "encoders.wheel_ticks_per_rev", "must be >= 1");
    }
    if (m->encoders.hitch_counts_per_rev < 2u ||
        (double)m->encoders.hitch_counts_per_rev > HITCH_RES_MAX) {
        return marv_mission_rd_fail(c, "encoders.hitch_counts_per_rev", "must be in 2..16777216");
    }
    for (i = 1; i <= n; ++i) {
        (void)snprintf(key, sizeof(key), "encoders.hitch_offset_deg[%d]", i - 1);
        if (check_finite(c, key, m->encoders.hitch_offset_deg[i]) != 0) {
            return -1;
        }
    }
    for (i = 1; i <= n; ++i) {
        (void)snprintf(key, sizeof(key), "encoders.hitch_sign[%d]", i - 1);
        if (m->encoders.hitch_sign[i] != 1 && m->encoders.hitch_sign[i] != -1) {
            return marv_mission_rd_fail(c, key, "must be 1 or -1 (got %d)",
                                        m->encoders.hitch_sign[i]);
        }
    }
    return 0;
}

int marv_mission_validate_spec(const marv_mission *m, const char *prefix, char *err,
                               size_t errlen)
{
    marv_mission_reader c;
    marv_mission_rd_init(&c, NULL, prefix, err, errlen);
    return marv_mission_check(&c, m) == 0 ? 0 : MARV_MISSION_E_INVALID;
}

/* ------------------------------------------------------------------------------------------ */
/* Documents and files                                                                        */

static int parse_and_check(marv_mission_reader *r, const marv_json_value *v, void *out)
{
    marv_mission *m = (marv_mission *)out;
    if (marv_mission_parse_case(r, v, m) != 0) {
        return -1;
    }
    return marv_mission_check(r, m);
}

static const char *name_of(const void *p) { return ((const marv_mission *)p)->name; }

int marv_mission_parse(const char *text, size_t len, const char *source, marv_arena *arena,
                       marv_mission_set *out, char *err, size_t errlen)
{
    void *cases = NULL;
    size_t count = 0;
    int rc;
    if (out == NULL) {
        if (err != NULL && errlen > 0) {
            (void)snprintf(err, errlen, "scenario error: (top level): NULL output");
        }
        return MARV_MISSION_E_INVALID;
    }
    rc = marv_mission_parse_document(text, len, source, arena, sizeof(marv_mission),
                                     parse_and_check, name_of, &cases, &count, err, errlen);
    out->cases = (marv_mission *)cases;
    out->count = count;
    return rc;
}

int marv_mission_load_file(const char *filename, const char *case_name, marv_arena *arena,
                           marv_mission *out, char *err, size_t errlen)
{
    marv_mission_set set;
    char *text = NULL;
    size_t len = 0, i, mark;
    int rc;
    if (out == NULL) {
        if (err != NULL && errlen > 0) {
            (void)snprintf(err, errlen, "scenario error: (top level): NULL output");
        }
        return MARV_MISSION_E_INVALID;
    }
    marv_mission_default(out);
    mark = marv_arena_mark(arena);
    rc = marv_mission_read_file(filename, arena, &text, &len, err, errlen);
    if (rc != 0) {
        return rc;
    }
    rc = marv_mission_parse(text, len, filename, arena, &set, err, errlen);
    if (rc != 0) {
        marv_arena_release(arena, mark);
        return rc;
    }
    for (i = 0; i < set.count; ++i) {
        if (case_name == NULL || strcmp(set.cases[i].name, case_name) == 0) {
            *out = set.cases[i];
            marv_arena_release(arena, mark);
            return 0;
        }
    }
    if (err != NULL && errlen > 0) {
        size_t used;
        (void)snprintf(err, errlen, "scenario error: %s: no case '%s' (cases:", filename, case_name);
        for (i = 0; i < set.count; ++i) {
            used = strlen(err);
            if (used + 1 < errlen) {
                (void)snprintf(err + used, errlen - used, "%s %s", i > 0 ? "," : "",
                         set.cases[i].name);
            }
        }
        used = strlen(err);
        if (used + 1 < errlen) {
            (void)snprintf(err + used, errlen - used, ")");
        }
    }
    marv_arena_release(arena, mark);
    return MARV_MISSION_E_NO_CASE;
}

/* ------------------------------------------------------------------------------------------ */
/* -> the core's params (the one place where double becomes marv_real)                       */

static marv_real r(double x) { return marv_from_double(x); }

int marv_mission_to_params(const marv_mission *m, marv_mission_params *p)
{
    const marv_mission_method_info *mi;
    int i, n;
    if (m == NULL || p == NULL) {
        return -1;
    }
    memset(p, 0, sizeof(*p));
    n = m->vehicle.n_trailers;
    if (n < 0) {
        n = 0;
    }
    if (n > MARV_MISSION_MAX_TRAILERS) {
        n = MARV_MISSION_MAX_TRAILERS;
    }
    p->path.type = m->path.type;
    switch (m->path.type) {
    case MARV_PATH_LEMNISCATE:
        p->path.a_m = r(m->path.a_m);
        break;
    case MARV_PATH_CIRCLE:
        p->path.r_m = r(m->path.r_m);
        break;
    case MARV_PATH_LINE:
        p->path.x0_m = r(m->path.x0_m);
        p->path.y0_m = r(m->path.y0_m);
        p->path.heading_rad = r(m->path.heading_deg * DEG2RAD);
        break;
    case MARV_PATH_POLYLINE:
        p->path.n_points = (uint32_t)(m->path.n_points > 0 ? m->path.n_points : 0);
        for (i = 0; i < m->path.n_points && i < MARV_MISSION_POLYLINE_MAX; ++i) {
            p->path.x_m[i] = r(m->path.points[i][0]);
            p->path.y_m[i] = r(m->path.points[i][1]);
        }
        break;
    case MARV_PATH_NONE:
    default:
        break;
    }
    p->speed_mps = r(m->speed_mps);
    p->drive = m->drive;
    p->duration_s = r(m->duration_s);

    p->chain.n_trailers = m->vehicle.n_trailers;
    for (i = 1; i <= n; ++i) {
        p->chain.L[i] = r(m->vehicle.L[i]);
    }
    for (i = 0; i < n; ++i) {
        p->chain.Lh[i] = r(m->vehicle.Lh[i]);
    }
    p->chain.b = r(m->vehicle.b_m);
    p->chain.track_m = r(m->vehicle.track_m);
    p->chain.wheel_radius_m = r(m->vehicle.wheel_radius_m);
    for (i = 0; i < 6; ++i) {
        p->theta[i] = r(m->vehicle.model_theta[i]);
    }

    p->calib.wheel_ticks_per_rev = m->encoders.wheel_ticks_per_rev;
    p->calib.hitch_counts_per_rev = m->encoders.hitch_counts_per_rev;
    for (i = 1; i <= n; ++i) {
        p->calib.hitch_offset_rad[i] = r(m->encoders.hitch_offset_deg[i] * DEG2RAD);
        p->calib.hitch_sign[i] = (int32_t)m->encoders.hitch_sign[i];
    }

    mi = marv_mission_method_info_get(m->method);
    p->gains.K1 = r(m->gains.K1);
    p->gains.K2 = r(m->gains.K2);
    p->gains.ku = r(m->gains.ku);
    p->gains.kw = r(m->gains.kw);
    p->gains.lambda_K1 = r(m->gains.lambda_K1);
    p->gains.lambda_ku = r(m->gains.lambda_ku);
    p->gains.lambda_kw = r(m->gains.lambda_kw);
    p->gains.method = (mi != NULL && mi->adjusts_gains) ? MARV_GAINS_PAPER : MARV_GAINS_FIXED;
    p->gains.unit = m->gains.gain_unit;
    p->gains.sign = m->gains.gain_sign;
    p->gains.update = m->gains.gain_update;
    p->gains.input = m->gains.gain_input;
    p->gains.law = mi != NULL ? mi->law : MARV_LAW_PAPER;
    p->gains.best_disabled = mi != NULL ? mi->best_disabled : 0u;

    p->limits.u_enabled = m->limits.u_enabled ? 1 : 0;
    p->limits.u_max_mps = m->limits.u_enabled ? r(m->limits.u_mps) : MARV_R(0.0);
    p->limits.w_enabled = m->limits.w_enabled ? 1 : 0;
    p->limits.w_max_rps = m->limits.w_enabled ? r(m->limits.w_dps * DEG2RAD) : MARV_R(0.0);
    p->limits.saturation = m->saturation;
    p->limits.jackknife_rad = r(m->limits.jackknife_deg * DEG2RAD);

    {
        const double ms = floor(m->control_dt_s * 1000.0 + 0.5);
        p->period_ms = (ms >= 0.0 && ms <= 4294967295.0) ? (uint32_t)ms : 0u;
    }

    p->start.x_m = r(m->initial.x_m);
    p->start.y_m = r(m->initial.y_m);
    p->start.psi_N_rad = r(m->initial.heading_deg * DEG2RAD);
    for (i = 1; i <= n; ++i) {
        p->start.gamma_rad[i] = r(m->initial.gamma_deg[i] * DEG2RAD);
    }
    return 0;
}

const char *marv_mission_section_of_code(int code)
{
    if (code <= -100 && code > -200) {
        return "vehicle";
    }
    if (code <= -200 && code > -300) {
        return "path";
    }
    if (code <= -321 && code >= -326) { /* MARV_DYN_E_THETA1..6 */
        return "vehicle.model_theta";
    }
    if (code == MARV_DYN_E_DT) {
        return "sim.control_dt_s";
    }
    if (code <= -300 && code > -400) {
        return "gains";
    }
    if (code <= -400 && code > -500) {
        return "encoders";
    }
    if (code <= -500 && code > -600) {
        return "limits";
    }
    if (code == MARV_MISSION_E_START) {
        return "initial";
    }
    if (code == MARV_MISSION_E_SPEED) {
        return "speed_mps";
    }
    if (code == MARV_MISSION_E_PERIOD) {
        return "sim.control_dt_s";
    }
    if (code == MARV_MISSION_E_HITCH_RES || code == MARV_MISSION_E_TICKS ||
        code == MARV_MISSION_E_HITCH_OFFSET || code == MARV_MISSION_E_HITCH_SIGN) {
        return "encoders";
    }
    return "(mission)";
}

int marv_mission_core_check(const marv_mission *m, const char *source, const char *prefix,
                            char *err, size_t errlen)
{
    marv_mission_params p;
    marv_controller_config cfg;
    marv_pose tractor;
    marv_mission_reader c;
    int rc;
    marv_mission_rd_init(&c, source, prefix, err, errlen);
    if (m == NULL || marv_mission_to_params(m, &p) != 0) {
        marv_mission_rd_error(&c, "NULL mission");
        return MARV_MISSION_E_INVALID;
    }
    rc = marv_mission_controller_config(&p, &cfg);
    if (rc == MARV_OK) {
        marv_real gamma[MARV_MAX_TRAILERS + 1];
        rc = marv_mission_start_pose(&p, &cfg, &tractor, gamma);
    }
    if (rc != MARV_OK) {
        marv_mission_rd_fail(&c, marv_mission_section_of_code(rc), "rejected by the controller (code %d)", rc);
        return MARV_MISSION_E_INVALID;
    }
    return 0;
}

/* ------------------------------------------------------------------------------------------ */
/* Canonical JSON                                                                             */

static void hook(const marv_mission_json_options *o, marv_mission_writer *w,
                 marv_mission_json_at at)
{
    if (o != NULL && o->hook != NULL) {
        o->hook(o->ctx, w, at);
    }
}

static int all_signs_positive(const marv_mission *m, int n)
{
    int i;
    for (i = 1; i <= n; ++i) {
        if (m->encoders.hitch_sign[i] != 1) {
            return 0;
        }
    }
    return 1;
}

static int theta_is_eq13(const double *t)
{
    int i;
    for (i = 0; i < 6; ++i) {
        if (t[i] != marv_mission_theta_eq13[i]) {
            return 0;
        }
    }
    return 1;
}

int marv_mission_to_json(const marv_mission *m, const marv_mission_json_options *opts,
                         char *buf, size_t cap)
{
    marv_mission_writer w;
    const marv_mission_method_info *mi;
    int i, n;
    double implied_jk = opts != NULL ? opts->implied_jackknife_deg : (double)NAN;
    marv_mission_wr_init(&w, buf, cap);
    if (m == NULL) {
        return -1;
    }
    n = m->vehicle.n_trailers;
    if (n < 1) {
        n = 1;
    }
    if (n > MARV_MISSION_MAX_TRAILERS) {
        n = MARV_MISSION_MAX_TRAILERS;
    }
    mi = marv_mission_method_info_get(m->method);
    marv_mission_wr_put(&w, "{\"name\":");
    {
        char name[MARV_MISSION_NAME_MAX];
        memcpy(name, m->name, sizeof(name));
        name[sizeof(name) - 1] = '\0';
        marv_mission_wr_str(&w, name);
    }
    marv_mission_wr_put(&w, ",\"path\":{\"type\":\"%s\"", marv_mission_path_type_name(m->path.type));
    switch (m->path.type) {
    case MARV_PATH_LEMNISCATE:
        marv_mission_wr_key_num(&w, "a_m", m->path.a_m, 1);
        break;
    case MARV_PATH_CIRCLE:
        marv_mission_wr_key_num(&w, "r_m", m->path.r_m, 1);
        break;
    case MARV_PATH_LINE:
        marv_mission_wr_key_num(&w, "x0_m", m->path.x0_m, 1);
        marv_mission_wr_key_num(&w, "y0_m", m->path.y0_m, 1);
        marv_mission_wr_key_num(&w, "heading_deg", m->path.heading_deg, 1);
        break;
    case MARV_PATH_POLYLINE:
        marv_mission_wr_put(&w, ",\"points\":[");
        for (i = 0; i < m->path.n_points && i < MARV_MISSION_POLYLINE_MAX; ++i) {
            marv_mission_wr_put(&w, "%s", i > 0 ? "," : "");
            marv_mission_wr_num_array(&w, m->path.points[i], 2);
        }
        marv_mission_wr_put(&w, "]");
        break;
    case MARV_PATH_NONE:
    default:
        break;
    }
    marv_mission_wr_put(&w, "}");
    marv_mission_wr_key_num(&w, "speed_mps", m->speed_mps, 1);
    if (m->drive != MARV_DRIVE_AUTO) {
        marv_mission_wr_put(&w, ",\"drive\":\"%s\"", marv_mission_drive_name(m->drive));
    }
    marv_mission_wr_key_num(&w, "duration_s", m->duration_s, 1);
    marv_mission_wr_put(&w, ",\"initial\":{");
    marv_mission_wr_key_num(&w, "x_m", m->initial.x_m, 0);
    marv_mission_wr_key_num(&w, "y_m", m->initial.y_m, 1);
    marv_mission_wr_key_num(&w, "heading_deg", m->initial.heading_deg, 1);
    for (i = 1; i <= n; ++i) {
        char key[24];
        (void)snprintf(key, sizeof(key), "gamma%d_deg", i);
        marv_mission_wr_key_num(&w, key, m->initial.gamma_deg[i], 1);
    }
    marv_mission_wr_put(&w, "},\"method\":\"%s\"", mi != NULL ? mi->name : "unknown");
    hook(opts, &w, MARV_MISSION_AT_SENSORS);
    marv_mission_wr_put(&w, ",\"limits\":{\"u_mps\":");
    if (m->limits.u_enabled) {
        marv_mission_wr_num(&w, m->limits.u_mps);
    } else {
        marv_mission_wr_put(&w, "null");
    }
    marv_mission_wr_put(&w, ",\"w_dps\":");
    if (m->limits.w_enabled) {
        marv_mission_wr_num(&w, m->limits.w_dps);
    } else {
        marv_mission_wr_put(&w, "null");
    }
    if (!(m->limits.jackknife_deg == implied_jk)) {
        marv_mission_wr_key_num(&w, "jackknife_deg", m->limits.jackknife_deg, 1);
    }
    marv_mission_wr_put(&w, "}");
    hook(opts, &w, MARV_MISSION_AT_SEED);
    marv_mission_wr_put(&w, ",\"vehicle\":{\"n_trailers\":%d", n);
    marv_mission_wr_key_num(&w, "L0_m", m->vehicle.Lh[0], 1);
    marv_mission_wr_put(&w, ",\"L_m\":");
    marv_mission_wr_num_array(&w, &m->vehicle.L[1], n);
    marv_mission_wr_put(&w, ",\"Lh_m\":");
    marv_mission_wr_num_array(&w, &m->vehicle.Lh[1], n - 1);
    marv_mission_wr_key_num(&w, "b_m", m->vehicle.b_m, 1);
    marv_mission_wr_key_num(&w, "track_m", m->vehicle.track_m, 1);
    marv_mission_wr_key_num(&w, "wheel_radius_m", m->vehicle.wheel_radius_m, 1);
    hook(opts, &w, MARV_MISSION_AT_VEHICLE_END);
    if (!theta_is_eq13(m->vehicle.model_theta)) {
        marv_mission_wr_put(&w, ",\"model_theta\":");
        marv_mission_wr_num_array(&w, m->vehicle.model_theta, 6);
    }
    marv_mission_wr_put(&w, "},\"gains\":{");
    marv_mission_wr_key_num(&w, "K1", m->gains.K1, 0);
    marv_mission_wr_key_num(&w, "K2", m->gains.K2, 1);
    marv_mission_wr_key_num(&w, "ku", m->gains.ku, 1);
    marv_mission_wr_key_num(&w, "kw", m->gains.kw, 1);
    marv_mission_wr_key_num(&w, "lambda_K1", m->gains.lambda_K1, 1);
    marv_mission_wr_key_num(&w, "lambda_ku", m->gains.lambda_ku, 1);
    marv_mission_wr_key_num(&w, "lambda_kw", m->gains.lambda_kw, 1);
    marv_mission_wr_put(&w,
                        ",\"gain_unit\":\"%s\",\"gain_sign\":\"%s\",\"gain_update\":\"%s\","
                        "\"gain_input\":\"%s\"}",
                        name_at(unit_names, COUNT_OF(unit_names), (int)m->gains.gain_unit),
                        name_at(sign_names, COUNT_OF(sign_names), (int)m->gains.gain_sign),
                        name_at(update_names, COUNT_OF(update_names), (int)m->gains.gain_update),
                        name_at(input_names, COUNT_OF(input_names), (int)m->gains.gain_input));
    marv_mission_wr_put(&w, ",\"sim\":{");
    hook(opts, &w, MARV_MISSION_AT_SIM_START);
    marv_mission_wr_key_num(&w, "control_dt_s", m->control_dt_s, 0);
    marv_mission_wr_put(&w, "},\"saturation\":\"%s\"", marv_mission_saturation_name(m->saturation));
    hook(opts, &w, MARV_MISSION_AT_JACKKNIFE);
    marv_mission_wr_put(&w, ",\"encoders\":{\"wheel_ticks_per_rev\":%lu,\"hitch_counts_per_rev\":%lu",
                        (unsigned long)m->encoders.wheel_ticks_per_rev,
                        (unsigned long)m->encoders.hitch_counts_per_rev);
    marv_mission_wr_put(&w, ",\"hitch_offset_deg\":");
    marv_mission_wr_num_array(&w, &m->encoders.hitch_offset_deg[1], n);
    if (!all_signs_positive(m, n)) {
        marv_mission_wr_put(&w, ",\"hitch_sign\":[");
        for (i = 1; i <= n; ++i) {
            marv_mission_wr_put(&w, "%s%d", i > 1 ? "," : "", m->encoders.hitch_sign[i]);
        }
        marv_mission_wr_put(&w, "]");
    }
    marv_mission_wr_put(&w, "}}");
    if (w.overflow || w.len > (size_t)INT_MAX) {
        return -1;
    }
    return (int)w.len;
}

int marv_mission_describe(const marv_mission *m, char *buf, size_t n)
{
    char path[96], drive[32];
    const marv_mission_method_info *mi;
    if (m == NULL || buf == NULL) {
        return -1;
    }
    switch (m->path.type) {
    case MARV_PATH_LEMNISCATE:
        (void)snprintf(path, sizeof(path), "lemniscate a=%.2f m", m->path.a_m);
        break;
    case MARV_PATH_CIRCLE:
        (void)snprintf(path, sizeof(path), "circle r=%.2f m", m->path.r_m);
        break;
    case MARV_PATH_LINE:
        (void)snprintf(path, sizeof(path), "line through (%.2f, %.2f) m heading %.1f deg",
                 m->path.x0_m, m->path.y0_m, m->path.heading_deg);
        break;
    case MARV_PATH_POLYLINE:
        (void)snprintf(path, sizeof(path), "polyline %d points", m->path.n_points);
        break;
    case MARV_PATH_NONE:
    default:
        (void)snprintf(path, sizeof(path), "unknown path");
        break;
    }
    drive[0] = '\0';
    if (m->drive != MARV_DRIVE_AUTO) {
        (void)snprintf(drive, sizeof(drive), " %s", marv_mission_drive_name(m->drive));
    }
    mi = marv_mission_method_info_get(m->method);
    return snprintf(buf, n, "%s (%s, speed %.2f m/s%s, %.1f s, method %s)", m->name, path,
                    m->speed_mps, drive, m->duration_s, mi != NULL ? mi->name : "unknown");
}
