/* Scenario files: JSON -> marv_sim_scenario, validation, canonical JSON. See scenario.h. */
#include "marv_sim/scenario.h"

#include <errno.h>
#include <locale.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "marv_sim/json.h"

#define SEED_MAX 9007199254740992.0 /* 2^53: exactly representable in JSON numbers */
#define HITCH_RES_MAX 16777216.0    /* 2^24 */
#define FILE_MAX_BYTES (64u * 1024u * 1024u)

/* ------------------------------------------------------------------------------------------ */
/* Method table: one row per accepted "method" value. Extend here (and in the enum).          */

static const marv_sim_method_info method_table[] = {
    {"fixed", MARV_SIM_METHOD_FIXED, 0, MARV_SIM_GAIN_UNIT_DEG, MARV_SIM_GAIN_SIGN_ABS,
     MARV_SIM_GAIN_UPDATE_NOMINAL, 0u, "no gain adjustment (constant K1, ku, kw)"},
    {"paper", MARV_SIM_METHOD_PAPER, 1, MARV_SIM_GAIN_UNIT_DEG, MARV_SIM_GAIN_SIGN_ABS,
     MARV_SIM_GAIN_UPDATE_NOMINAL, 0u,
     "eqs. 26-28: K = K_nominal / (1 + lambda |w0_ref|), w0_ref in deg/s"},
    {"paper_rad", MARV_SIM_METHOD_PAPER_RAD, 1, MARV_SIM_GAIN_UNIT_RAD, MARV_SIM_GAIN_SIGN_ABS,
     MARV_SIM_GAIN_UPDATE_NOMINAL, MARV_SIM_PIN_UNIT,
     "eqs. 26-28 with w0_ref in rad/s"},
    {"paper_compound", MARV_SIM_METHOD_PAPER_COMPOUND, 1, MARV_SIM_GAIN_UNIT_DEG,
     MARV_SIM_GAIN_SIGN_ABS, MARV_SIM_GAIN_UPDATE_COMPOUND, MARV_SIM_PIN_UPDATE,
     "eqs. 26-28 read literally: K = K_previous / (1 + lambda |w0_ref|) every update"},
};

#define METHOD_COUNT (sizeof(method_table) / sizeof(method_table[0]))

const marv_sim_method_info *marv_sim_method_table(size_t *n)
{
    if (n != NULL) {
        *n = METHOD_COUNT;
    }
    return method_table;
}

const marv_sim_method_info *marv_sim_method_find(const char *name)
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

const marv_sim_method_info *marv_sim_method_info_get(marv_sim_method id)
{
    size_t i;
    for (i = 0; i < METHOD_COUNT; ++i) {
        if (method_table[i].id == id) {
            return &method_table[i];
        }
    }
    return NULL;
}

static const char *const path_type_names[] = {"lemniscate", "circle", "line", "polyline"};
static const char *const sensor_names[] = {"ideal", "encoders"};
static const char *const saturation_names[] = {"drive", "curvature"};
static const char *const unit_names[] = {"deg", "rad"};
static const char *const sign_names[] = {"abs", "positive"};
static const char *const update_names[] = {"nominal", "compound"};
static const char *const input_names[] = {"kinematic", "command"};

#define COUNT_OF(a) (sizeof(a) / sizeof((a)[0]))

const char *marv_sim_path_type_name(marv_sim_path_type t)
{
    return (unsigned)t < COUNT_OF(path_type_names) ? path_type_names[t] : "unknown";
}

const char *marv_sim_sensor_mode_name(marv_sim_sensor_mode m)
{
    return (unsigned)m < COUNT_OF(sensor_names) ? sensor_names[m] : "unknown";
}

const char *marv_sim_saturation_name(marv_sim_saturation s)
{
    return (unsigned)s < COUNT_OF(saturation_names) ? saturation_names[s] : "unknown";
}

/* ------------------------------------------------------------------------------------------ */
/* Defaults                                                                                   */

static void vehicle_default(marv_sim_vehicle *v, int n)
{
    marv_sim_plant_params p;
    int i;
    marv_sim_plant_params_default_n(&p, n);
    memset(v, 0, sizeof(*v));
    v->n_trailers = p.n_trailers;
    for (i = 0; i < MARV_SIM_MAX_ELEMENTS; ++i) {
        v->L[i] = p.L[i];
        v->Lh[i] = p.Lh[i];
    }
    v->b_m = p.b;
    v->track_m = p.track;
    v->wheel_radius_m = p.wheel_radius;
    for (i = 0; i < 6; ++i) {
        v->theta[i] = p.theta[i];
    }
}

static void gains_for_method(marv_sim_gains *g, marv_sim_method m)
{
    const marv_sim_method_info *mi = marv_sim_method_info_get(m);
    if (mi != NULL) {
        g->gain_unit = mi->unit;
        g->gain_sign = mi->sign;
        g->gain_update = mi->update;
    }
}

void marv_sim_scenario_default(marv_sim_scenario *sc)
{
    if (sc == NULL) {
        return;
    }
    memset(sc, 0, sizeof(*sc));
    sc->path.type = MARV_SIM_PATH_LEMNISCATE;
    sc->method = MARV_SIM_METHOD_PAPER;
    sc->sensors = MARV_SIM_SENSORS_IDEAL;
    sc->u_limit_enabled = 1;
    sc->u_limit_mps = 0.75;
    sc->w_limit_enabled = 1;
    sc->w_limit_dps = 100.0;
    sc->seed = 1u;
    vehicle_default(&sc->vehicle, 2);
    sc->gains.K1 = 0.8;
    sc->gains.K2 = 0.8;
    sc->gains.ku = 4.0;
    sc->gains.kw = 4.0;
    sc->gains.lambda_K1 = 0.015;
    sc->gains.lambda_ku = 0.2;
    sc->gains.lambda_kw = 0.1;
    gains_for_method(&sc->gains, sc->method);
    sc->rk4_dt_s = 0.001;
    sc->control_dt_s = 0.1;
    sc->saturation = MARV_SIM_SAT_DRIVE;
    sc->jackknife_deg = 90.0;
    sc->hitch_noise_counts_std = 0.0;
    sc->wheel_ticks_per_rev = MARV_SIM_P3DX_TICKS_PER_REV;
    sc->hitch_counts_per_rev = MARV_SIM_HITCH_COUNTS_12BIT;
}

/* ------------------------------------------------------------------------------------------ */
/* Error context with a key path                                                              */

typedef struct {
    char path[512];
    size_t plen;
    char *err;
    size_t errlen;
    const char *source;
    int failed;
} ctx;

static void ctx_init(ctx *c, const char *source, const char *prefix, char *err, size_t errlen)
{
    memset(c, 0, sizeof(*c));
    c->err = err;
    c->errlen = errlen;
    c->source = source;
    if (prefix != NULL && prefix[0] != '\0') {
        snprintf(c->path, sizeof(c->path), "%s", prefix);
        c->plen = strlen(c->path);
    }
    if (err != NULL && errlen > 0) {
        err[0] = '\0';
    }
}

static void cerr(ctx *c, const char *fmt, ...)
{
    va_list ap;
    char msg[320];
    if (c->failed) {
        return;
    }
    c->failed = 1;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof(msg), fmt, ap);
    va_end(ap);
    if (c->err != NULL && c->errlen > 0) {
        snprintf(c->err, c->errlen, "scenario error: %s%s%s: %s",
                 c->source != NULL ? c->source : "", c->source != NULL ? ": " : "",
                 c->plen > 0 ? c->path : "(top level)", msg);
    }
}

/* Append text to the path, with non-printable bytes shown as '?'. */
static void path_append(ctx *c, const char *s, size_t n)
{
    size_t i;
    for (i = 0; i < n && c->plen + 1 < sizeof(c->path); ++i) {
        unsigned char ch = (unsigned char)s[i];
        c->path[c->plen++] = (ch >= 0x20u && ch < 0x7Fu) ? (char)ch : '?';
    }
    c->path[c->plen] = '\0';
}

static size_t push_keyn(ctx *c, const char *key, size_t n)
{
    size_t saved = c->plen;
    if (n > 60) {
        n = 60;
    }
    if (c->plen > 0) {
        path_append(c, ".", 1);
    }
    path_append(c, key, n);
    return saved;
}

static size_t push_key(ctx *c, const char *key) { return push_keyn(c, key, strlen(key)); }

static size_t push_index(ctx *c, size_t i)
{
    char b[32];
    size_t saved = c->plen;
    snprintf(b, sizeof(b), "[%lu]", (unsigned long)i);
    path_append(c, b, strlen(b));
    return saved;
}

static void pop(ctx *c, size_t saved)
{
    c->plen = saved;
    c->path[saved] = '\0';
}

/* ------------------------------------------------------------------------------------------ */
/* Typed getters. Return 1 = value read, 0 = key absent, -1 = error reported.                 */

static const char *tname(const marv_json_value *v) { return marv_json_type_name(v->type); }

static int need_object(ctx *c, const marv_json_value *v)
{
    if (v->type != MARV_JSON_OBJECT) {
        cerr(c, "must be an object (got %s)", tname(v));
        return -1;
    }
    return 0;
}

/* Every member of obj must be one of allowed[]. */
static int check_keys(ctx *c, const marv_json_value *obj, const char *const *allowed,
                      size_t n_allowed)
{
    size_t i, j;
    for (i = 0; i < obj->u.object.count; ++i) {
        const marv_json_member *m = &obj->u.object.members[i];
        int ok = 0;
        for (j = 0; j < n_allowed; ++j) {
            if (strlen(allowed[j]) == m->key_len && memcmp(allowed[j], m->key, m->key_len) == 0) {
                ok = 1;
                break;
            }
        }
        if (!ok) {
            char list[256];
            size_t len = 0;
            list[0] = '\0';
            for (j = 0; j < n_allowed && len < sizeof(list); ++j) {
                int w = snprintf(list + len, sizeof(list) - len, "%s%s", j > 0 ? ", " : "",
                                 allowed[j]);
                if (w < 0) {
                    break;
                }
                len += (size_t)w;
            }
            push_keyn(c, m->key, m->key_len);
            cerr(c, "unknown key (expected one of: %s)", list);
            return -1;
        }
    }
    return 0;
}

static int get_member(ctx *c, const marv_json_value *obj, const char *key, int required,
                      const marv_json_value **out)
{
    const marv_json_value *v = marv_json_get(obj, key);
    if (v == NULL) {
        if (required) {
            size_t s = push_key(c, key);
            cerr(c, "missing required key");
            pop(c, s);
            return -1;
        }
        return 0;
    }
    *out = v;
    return 1;
}

static int get_number(ctx *c, const marv_json_value *obj, const char *key, int required,
                      double *out)
{
    const marv_json_value *v = NULL;
    int rc = get_member(c, obj, key, required, &v);
    if (rc <= 0) {
        return rc;
    }
    if (v->type != MARV_JSON_NUMBER) {
        size_t s = push_key(c, key);
        cerr(c, "must be a number (got %s)", tname(v));
        pop(c, s);
        return -1;
    }
    *out = v->u.number;
    return 1;
}

/* Number or null: null -> *enabled = 0. */
static int get_number_or_null(ctx *c, const marv_json_value *obj, const char *key, double *out,
                              int *enabled)
{
    const marv_json_value *v = NULL;
    int rc = get_member(c, obj, key, 0, &v);
    if (rc <= 0) {
        return rc;
    }
    if (v->type == MARV_JSON_NULL) {
        *enabled = 0;
        return 1;
    }
    if (v->type != MARV_JSON_NUMBER) {
        size_t s = push_key(c, key);
        cerr(c, "must be a number or null (got %s)", tname(v));
        pop(c, s);
        return -1;
    }
    *enabled = 1;
    *out = v->u.number;
    return 1;
}

/* Integer in [lo, hi]. */
static int get_integer(ctx *c, const marv_json_value *obj, const char *key, double lo,
                       double hi, double *out)
{
    const marv_json_value *v = NULL;
    double d;
    int rc = get_member(c, obj, key, 0, &v);
    if (rc <= 0) {
        return rc;
    }
    if (v->type != MARV_JSON_NUMBER) {
        size_t s = push_key(c, key);
        cerr(c, "must be an integer (got %s)", tname(v));
        pop(c, s);
        return -1;
    }
    d = v->u.number;
    if (floor(d) != d || d < lo || d > hi) {
        size_t s = push_key(c, key);
        cerr(c, "must be an integer in %.17g..%.17g (got %.17g)", lo, hi, d);
        pop(c, s);
        return -1;
    }
    *out = d;
    return 1;
}

static void quoted_list(char *buf, size_t n, const char *const *names, size_t count)
{
    size_t i, len = 0;
    buf[0] = '\0';
    for (i = 0; i < count && len < n; ++i) {
        int w = snprintf(buf + len, n - len, "%s\"%s\"", i > 0 ? ", " : "", names[i]);
        if (w < 0) {
            return;
        }
        len += (size_t)w;
    }
}

static int get_string(ctx *c, const marv_json_value *obj, const char *key, int required,
                      const marv_json_value **out)
{
    const marv_json_value *v = NULL;
    int rc = get_member(c, obj, key, required, &v);
    if (rc <= 0) {
        return rc;
    }
    if (v->type != MARV_JSON_STRING) {
        size_t s = push_key(c, key);
        cerr(c, "must be a string (got %s)", tname(v));
        pop(c, s);
        return -1;
    }
    *out = v;
    return 1;
}

static int get_enum(ctx *c, const marv_json_value *obj, const char *key,
                    const char *const *names, size_t count, int *out)
{
    const marv_json_value *v = NULL;
    size_t i;
    char list[160];
    int rc = get_string(c, obj, key, 0, &v);
    if (rc <= 0) {
        return rc;
    }
    for (i = 0; i < count; ++i) {
        if (strlen(names[i]) == v->u.string.len && strcmp(names[i], v->u.string.s) == 0) {
            *out = (int)i;
            return 1;
        }
    }
    quoted_list(list, sizeof(list), names, count);
    {
        size_t s = push_key(c, key);
        cerr(c, "must be one of %s (got \"%.40s\")", list, v->u.string.s);
        pop(c, s);
    }
    return -1;
}

/* Array of numbers with exactly `want` entries. */
static int get_number_array(ctx *c, const marv_json_value *obj, const char *key, size_t want,
                            const char *want_text, double *out)
{
    const marv_json_value *v = NULL;
    size_t i, s;
    int rc = get_member(c, obj, key, 0, &v);
    if (rc <= 0) {
        return rc;
    }
    s = push_key(c, key);
    if (v->type != MARV_JSON_ARRAY) {
        cerr(c, "must be an array of numbers (got %s)", tname(v));
        return -1;
    }
    if (v->u.array.count != want) {
        cerr(c, "must have %s = %lu entries (got %lu)", want_text, (unsigned long)want,
             (unsigned long)v->u.array.count);
        return -1;
    }
    for (i = 0; i < want; ++i) {
        const marv_json_value *e = v->u.array.items[i];
        if (e->type != MARV_JSON_NUMBER) {
            push_index(c, i);
            cerr(c, "must be a number (got %s)", tname(e));
            return -1;
        }
        out[i] = e->u.number;
    }
    pop(c, s);
    return 1;
}

/* ------------------------------------------------------------------------------------------ */
/* Sections                                                                                   */

static int parse_vehicle(ctx *c, const marv_json_value *v, marv_sim_vehicle *veh)
{
    static const char *const keys[] = {"n_trailers", "L0_m", "L_m", "Lh_m", "b_m",
                                       "track_m", "wheel_radius_m", "theta"};
    double d = 0.0;
    double tmp[MARV_SIM_MAX_ELEMENTS];
    int n = 2, i, rc;
    char what[48];
    if (need_object(c, v) != 0 || check_keys(c, v, keys, COUNT_OF(keys)) != 0) {
        return -1;
    }
    rc = get_integer(c, v, "n_trailers", 1.0, (double)MARV_SIM_MAX_TRAILERS, &d);
    if (rc < 0) {
        return -1;
    }
    if (rc > 0) {
        n = (int)d;
    }
    vehicle_default(veh, n);
    if (get_number(c, v, "L0_m", 0, &veh->Lh[0]) < 0) {
        return -1;
    }
    snprintf(what, sizeof(what), "n_trailers");
    rc = get_number_array(c, v, "L_m", (size_t)n, what, tmp);
    if (rc < 0) {
        return -1;
    }
    if (rc > 0) {
        for (i = 1; i <= n; ++i) {
            veh->L[i] = tmp[i - 1];
        }
    }
    snprintf(what, sizeof(what), "n_trailers - 1");
    rc = get_number_array(c, v, "Lh_m", (size_t)(n - 1), what, tmp);
    if (rc < 0) {
        return -1;
    }
    if (rc > 0) {
        for (i = 1; i < n; ++i) {
            veh->Lh[i] = tmp[i - 1];
        }
    }
    if (get_number(c, v, "b_m", 0, &veh->b_m) < 0 ||
        get_number(c, v, "track_m", 0, &veh->track_m) < 0 ||
        get_number(c, v, "wheel_radius_m", 0, &veh->wheel_radius_m) < 0) {
        return -1;
    }
    if (get_number_array(c, v, "theta", 6, "6", veh->theta) < 0) {
        return -1;
    }
    return 0;
}

static int parse_path(ctx *c, const marv_json_value *v, marv_sim_path_spec *p)
{
    static const char *const k_lem[] = {"type", "a_m"};
    static const char *const k_circ[] = {"type", "r_m"};
    static const char *const k_line[] = {"type", "x0_m", "y0_m", "heading_deg"};
    static const char *const k_poly[] = {"type", "points"};
    int type = 0, rc;
    if (need_object(c, v) != 0) {
        return -1;
    }
    rc = get_enum(c, v, "type", path_type_names, COUNT_OF(path_type_names), &type);
    if (rc < 0) {
        return -1;
    }
    if (rc == 0) {
        size_t s = push_key(c, "type");
        cerr(c, "missing required key");
        pop(c, s);
        return -1;
    }
    memset(p, 0, sizeof(*p));
    p->type = (marv_sim_path_type)type;
    switch (p->type) {
    case MARV_SIM_PATH_LEMNISCATE:
        if (check_keys(c, v, k_lem, COUNT_OF(k_lem)) != 0 ||
            get_number(c, v, "a_m", 1, &p->a_m) < 0) {
            return -1;
        }
        break;
    case MARV_SIM_PATH_CIRCLE:
        if (check_keys(c, v, k_circ, COUNT_OF(k_circ)) != 0 ||
            get_number(c, v, "r_m", 1, &p->r_m) < 0) {
            return -1;
        }
        break;
    case MARV_SIM_PATH_LINE:
        if (check_keys(c, v, k_line, COUNT_OF(k_line)) != 0 ||
            get_number(c, v, "x0_m", 1, &p->x0_m) < 0 ||
            get_number(c, v, "y0_m", 1, &p->y0_m) < 0 ||
            get_number(c, v, "heading_deg", 1, &p->heading_deg) < 0) {
            return -1;
        }
        break;
    case MARV_SIM_PATH_POLYLINE: {
        const marv_json_value *pts = NULL;
        size_t i, s;
        if (check_keys(c, v, k_poly, COUNT_OF(k_poly)) != 0 ||
            get_member(c, v, "points", 1, &pts) < 0) {
            return -1;
        }
        s = push_key(c, "points");
        if (pts->type != MARV_JSON_ARRAY) {
            cerr(c, "must be an array of [x, y] points (got %s)", tname(pts));
            return -1;
        }
        if (pts->u.array.count < MARV_SIM_POLYLINE_MIN ||
            pts->u.array.count > MARV_SIM_POLYLINE_MAX) {
            cerr(c, "must have %d..%d points (got %lu)", MARV_SIM_POLYLINE_MIN,
                 MARV_SIM_POLYLINE_MAX, (unsigned long)pts->u.array.count);
            return -1;
        }
        for (i = 0; i < pts->u.array.count; ++i) {
            const marv_json_value *pt = pts->u.array.items[i];
            size_t j, s2 = push_index(c, i);
            if (pt->type != MARV_JSON_ARRAY || pt->u.array.count != 2) {
                cerr(c, "must be an array of 2 numbers [x, y]");
                return -1;
            }
            for (j = 0; j < 2; ++j) {
                const marv_json_value *e = pt->u.array.items[j];
                if (e->type != MARV_JSON_NUMBER) {
                    push_index(c, j);
                    cerr(c, "must be a number (got %s)", tname(e));
                    return -1;
                }
                p->points[i][j] = e->u.number;
            }
            pop(c, s2);
        }
        p->n_points = (int)pts->u.array.count;
        pop(c, s);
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

static int parse_initial(ctx *c, const marv_json_value *v, int n, marv_sim_scenario *sc)
{
    size_t i;
    if (need_object(c, v) != 0) {
        return -1;
    }
    for (i = 0; i < v->u.object.count; ++i) {
        const marv_json_member *m = &v->u.object.members[i];
        int k = gamma_key_index(m->key, m->key_len);
        if (k > 0) {
            size_t s = push_keyn(c, m->key, m->key_len);
            if (k > n) {
                cerr(c, "hitch %d does not exist (vehicle.n_trailers = %d)", k, n);
                return -1;
            }
            if (m->value->type != MARV_JSON_NUMBER) {
                cerr(c, "must be a number (got %s)", tname(m->value));
                return -1;
            }
            sc->initial.gamma_deg[k] = m->value->u.number;
            pop(c, s);
        } else if (!(m->key_len == 3 && memcmp(m->key, "x_m", 3) == 0) &&
                   !(m->key_len == 3 && memcmp(m->key, "y_m", 3) == 0) &&
                   !(m->key_len == 11 && memcmp(m->key, "heading_deg", 11) == 0)) {
            push_keyn(c, m->key, m->key_len);
            cerr(c, "unknown key (expected one of: x_m, y_m, heading_deg, gamma1_deg.."
                    "gamma%d_deg)", n);
            return -1;
        }
    }
    if (get_number(c, v, "x_m", 1, &sc->initial.x_m) < 0 ||
        get_number(c, v, "y_m", 1, &sc->initial.y_m) < 0 ||
        get_number(c, v, "heading_deg", 1, &sc->initial.heading_deg) < 0) {
        return -1;
    }
    return 0;
}

static int parse_gains(ctx *c, const marv_json_value *v, marv_sim_scenario *sc)
{
    static const char *const keys[] = {"K1", "K2", "ku", "kw", "lambda_K1", "lambda_ku",
                                       "lambda_kw", "gain_unit", "gain_sign", "gain_update",
                                       "gain_input"};
    marv_sim_gains *g = &sc->gains;
    int e = 0, rc;
    if (need_object(c, v) != 0 || check_keys(c, v, keys, COUNT_OF(keys)) != 0) {
        return -1;
    }
    if (get_number(c, v, "K1", 0, &g->K1) < 0 || get_number(c, v, "K2", 0, &g->K2) < 0 ||
        get_number(c, v, "ku", 0, &g->ku) < 0 || get_number(c, v, "kw", 0, &g->kw) < 0 ||
        get_number(c, v, "lambda_K1", 0, &g->lambda_K1) < 0 ||
        get_number(c, v, "lambda_ku", 0, &g->lambda_ku) < 0 ||
        get_number(c, v, "lambda_kw", 0, &g->lambda_kw) < 0) {
        return -1;
    }
    rc = get_enum(c, v, "gain_unit", unit_names, COUNT_OF(unit_names), &e);
    if (rc < 0) {
        return -1;
    }
    if (rc > 0) {
        g->gain_unit = (marv_sim_gain_unit)e;
    }
    rc = get_enum(c, v, "gain_sign", sign_names, COUNT_OF(sign_names), &e);
    if (rc < 0) {
        return -1;
    }
    if (rc > 0) {
        g->gain_sign = (marv_sim_gain_sign)e;
    }
    rc = get_enum(c, v, "gain_update", update_names, COUNT_OF(update_names), &e);
    if (rc < 0) {
        return -1;
    }
    if (rc > 0) {
        g->gain_update = (marv_sim_gain_update)e;
    }
    rc = get_enum(c, v, "gain_input", input_names, COUNT_OF(input_names), &e);
    if (rc < 0) {
        return -1;
    }
    if (rc > 0) {
        g->gain_input = (marv_sim_gain_input)e;
    }
    return 0;
}

static int parse_section(ctx *c, const marv_json_value *obj, const char *key,
                         const marv_json_value **out)
{
    const marv_json_value *v = NULL;
    int rc = get_member(c, obj, key, 0, &v);
    if (rc > 0) {
        *out = v;
    }
    return rc;
}

static int parse_scenario(ctx *c, const marv_json_value *v, marv_sim_scenario *sc)
{
    static const char *const keys[] = {
        "name",     "path",   "speed_mps", "duration_s", "initial",       "method",
        "sensors",  "limits", "seed",      "vehicle",    "gains",         "sim",
        "saturation", "jackknife_deg", "noise", "encoders"};
    const marv_json_value *sec = NULL, *str = NULL;
    size_t s;
    int rc, e = 0;
    double d = 0.0;

    marv_sim_scenario_default(sc);
    if (need_object(c, v) != 0 || check_keys(c, v, keys, COUNT_OF(keys)) != 0) {
        return -1;
    }
    /* name */
    if (get_string(c, v, "name", 1, &str) < 0) {
        return -1;
    }
    if (str->u.string.len == 0 || str->u.string.len >= MARV_SIM_SCENARIO_NAME_MAX ||
        strlen(str->u.string.s) != str->u.string.len) {
        s = push_key(c, "name");
        cerr(c, "must be 1..%d characters of [A-Za-z0-9_.+-]", MARV_SIM_SCENARIO_NAME_MAX - 1);
        pop(c, s);
        return -1;
    }
    memcpy(sc->name, str->u.string.s, str->u.string.len + 1);

    /* vehicle first: n_trailers shapes initial and encoders */
    rc = parse_section(c, v, "vehicle", &sec);
    if (rc > 0) {
        s = push_key(c, "vehicle");
        if (parse_vehicle(c, sec, &sc->vehicle) != 0) {
            return -1;
        }
        pop(c, s);
    }

    /* path */
    if (get_member(c, v, "path", 1, &sec) < 0) {
        return -1;
    }
    s = push_key(c, "path");
    if (parse_path(c, sec, &sc->path) != 0) {
        return -1;
    }
    pop(c, s);

    if (get_number(c, v, "speed_mps", 1, &sc->speed_mps) < 0 ||
        get_number(c, v, "duration_s", 1, &sc->duration_s) < 0) {
        return -1;
    }

    if (get_member(c, v, "initial", 1, &sec) < 0) {
        return -1;
    }
    s = push_key(c, "initial");
    if (parse_initial(c, sec, sc->vehicle.n_trailers, sc) != 0) {
        return -1;
    }
    pop(c, s);

    /* method, then gains (whose gain_* default from the method) */
    rc = get_string(c, v, "method", 0, &str);
    if (rc < 0) {
        return -1;
    }
    if (rc > 0) {
        const marv_sim_method_info *mi = marv_sim_method_find(str->u.string.s);
        if (mi == NULL || strlen(str->u.string.s) != str->u.string.len) {
            size_t n = 0, i;
            char list[200];
            const char *names[16];
            const marv_sim_method_info *t = marv_sim_method_table(&n);
            for (i = 0; i < n && i < COUNT_OF(names); ++i) {
                names[i] = t[i].name;
            }
            quoted_list(list, sizeof(list), names, i);
            s = push_key(c, "method");
            cerr(c, "must be one of %s (got \"%.40s\")", list, str->u.string.s);
            pop(c, s);
            return -1;
        }
        sc->method = mi->id;
        gains_for_method(&sc->gains, sc->method);
    }
    rc = parse_section(c, v, "gains", &sec);
    if (rc > 0) {
        s = push_key(c, "gains");
        if (parse_gains(c, sec, sc) != 0) {
            return -1;
        }
        pop(c, s);
    }

    rc = get_enum(c, v, "sensors", sensor_names, COUNT_OF(sensor_names), &e);
    if (rc < 0) {
        return -1;
    }
    if (rc > 0) {
        sc->sensors = (marv_sim_sensor_mode)e;
    }

    rc = parse_section(c, v, "limits", &sec);
    if (rc > 0) {
        static const char *const lk[] = {"u_mps", "w_dps"};
        s = push_key(c, "limits");
        if (need_object(c, sec) != 0 || check_keys(c, sec, lk, COUNT_OF(lk)) != 0 ||
            get_number_or_null(c, sec, "u_mps", &sc->u_limit_mps, &sc->u_limit_enabled) < 0 ||
            get_number_or_null(c, sec, "w_dps", &sc->w_limit_dps, &sc->w_limit_enabled) < 0) {
            return -1;
        }
        pop(c, s);
    }

    rc = get_integer(c, v, "seed", 0.0, SEED_MAX, &d);
    if (rc < 0) {
        return -1;
    }
    if (rc > 0) {
        sc->seed = (uint64_t)d;
    }

    rc = parse_section(c, v, "sim", &sec);
    if (rc > 0) {
        static const char *const sk[] = {"rk4_dt_s", "control_dt_s"};
        s = push_key(c, "sim");
        if (need_object(c, sec) != 0 || check_keys(c, sec, sk, COUNT_OF(sk)) != 0 ||
            get_number(c, sec, "rk4_dt_s", 0, &sc->rk4_dt_s) < 0 ||
            get_number(c, sec, "control_dt_s", 0, &sc->control_dt_s) < 0) {
            return -1;
        }
        pop(c, s);
    }

    rc = get_enum(c, v, "saturation", saturation_names, COUNT_OF(saturation_names), &e);
    if (rc < 0) {
        return -1;
    }
    if (rc > 0) {
        sc->saturation = (marv_sim_saturation)e;
    }

    if (get_number(c, v, "jackknife_deg", 0, &sc->jackknife_deg) < 0) {
        return -1;
    }

    rc = parse_section(c, v, "noise", &sec);
    if (rc > 0) {
        static const char *const nk[] = {"hitch_counts_std"};
        s = push_key(c, "noise");
        if (need_object(c, sec) != 0 || check_keys(c, sec, nk, COUNT_OF(nk)) != 0 ||
            get_number(c, sec, "hitch_counts_std", 0, &sc->hitch_noise_counts_std) < 0) {
            return -1;
        }
        pop(c, s);
    }

    rc = parse_section(c, v, "encoders", &sec);
    if (rc > 0) {
        static const char *const ek[] = {"wheel_ticks_per_rev", "hitch_counts_per_rev",
                                         "hitch_offset_deg"};
        double tmp[MARV_SIM_MAX_ELEMENTS];
        int i, n = sc->vehicle.n_trailers;
        s = push_key(c, "encoders");
        if (need_object(c, sec) != 0 || check_keys(c, sec, ek, COUNT_OF(ek)) != 0) {
            return -1;
        }
        rc = get_integer(c, sec, "wheel_ticks_per_rev", 1.0, 4294967295.0, &d);
        if (rc < 0) {
            return -1;
        }
        if (rc > 0) {
            sc->wheel_ticks_per_rev = (uint32_t)d;
        }
        rc = get_integer(c, sec, "hitch_counts_per_rev", 2.0, HITCH_RES_MAX, &d);
        if (rc < 0) {
            return -1;
        }
        if (rc > 0) {
            sc->hitch_counts_per_rev = (uint32_t)d;
        }
        rc = get_number_array(c, sec, "hitch_offset_deg", (size_t)n, "vehicle.n_trailers", tmp);
        if (rc < 0) {
            return -1;
        }
        if (rc > 0) {
            for (i = 1; i <= n; ++i) {
                sc->hitch_offset_deg[i] = tmp[i - 1];
            }
        }
        pop(c, s);
    }
    return 0;
}

/* ------------------------------------------------------------------------------------------ */
/* Validation of a filled struct                                                              */

static int finite_d(double v) { return isfinite(v) ? 1 : 0; }

static int name_ok(const char *name)
{
    size_t i, n = strlen(name);
    if (n == 0 || n >= MARV_SIM_SCENARIO_NAME_MAX) {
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

/* Reports "<path>: must be ..." for one field; returns -1 on failure. */
static int vfail(ctx *c, const char *key, const char *fmt, ...)
{
    va_list ap;
    char msg[256];
    size_t s = push_key(c, key);
    va_start(ap, fmt);
    vsnprintf(msg, sizeof(msg), fmt, ap);
    va_end(ap);
    cerr(c, "%s", msg);
    pop(c, s);
    return -1;
}

static int check_pos(ctx *c, const char *key, double v)
{
    if (!finite_d(v) || !(v > 0.0)) {
        return vfail(c, key, "must be > 0");
    }
    return 0;
}

static int check_nonneg(ctx *c, const char *key, double v)
{
    if (!finite_d(v) || !(v >= 0.0)) {
        return vfail(c, key, "must be >= 0");
    }
    return 0;
}

static int check_finite(ctx *c, const char *key, double v)
{
    if (!finite_d(v)) {
        return vfail(c, key, "must be a finite number");
    }
    return 0;
}

static int validate_ctx(ctx *c, const marv_sim_scenario *sc)
{
    char key[64];
    int i, n;
    const marv_sim_method_info *mi;
    if (!name_ok(sc->name)) {
        return vfail(c, "name", "must be 1..%d characters of [A-Za-z0-9_.+-]",
                     MARV_SIM_SCENARIO_NAME_MAX - 1);
    }
    switch (sc->path.type) {
    case MARV_SIM_PATH_LEMNISCATE:
        if (check_pos(c, "path.a_m", sc->path.a_m) != 0) {
            return -1;
        }
        break;
    case MARV_SIM_PATH_CIRCLE:
        if (check_pos(c, "path.r_m", sc->path.r_m) != 0) {
            return -1;
        }
        break;
    case MARV_SIM_PATH_LINE:
        if (check_finite(c, "path.x0_m", sc->path.x0_m) != 0 ||
            check_finite(c, "path.y0_m", sc->path.y0_m) != 0 ||
            check_finite(c, "path.heading_deg", sc->path.heading_deg) != 0) {
            return -1;
        }
        break;
    case MARV_SIM_PATH_POLYLINE:
        if (sc->path.n_points < MARV_SIM_POLYLINE_MIN ||
            sc->path.n_points > MARV_SIM_POLYLINE_MAX) {
            return vfail(c, "path.points", "must have %d..%d points (got %d)",
                         MARV_SIM_POLYLINE_MIN, MARV_SIM_POLYLINE_MAX, sc->path.n_points);
        }
        for (i = 0; i < sc->path.n_points; ++i) {
            snprintf(key, sizeof(key), "path.points[%d]", i);
            if (!finite_d(sc->path.points[i][0]) || !finite_d(sc->path.points[i][1])) {
                return vfail(c, key, "must be finite");
            }
            if (i > 0 && sc->path.points[i][0] == sc->path.points[i - 1][0] &&
                sc->path.points[i][1] == sc->path.points[i - 1][1]) {
                return vfail(c, key, "must differ from the previous point (zero-length segment)");
            }
        }
        break;
    default:
        return vfail(c, "path.type", "invalid path type");
    }
    if (!finite_d(sc->speed_mps) || fabs(sc->speed_mps) > MARV_SIM_SPEED_MAX_MPS) {
        return vfail(c, "speed_mps", "must be within +-%.1f m/s", MARV_SIM_SPEED_MAX_MPS);
    }
    if (!finite_d(sc->duration_s) || !(sc->duration_s > 0.0)) {
        return vfail(c, "duration_s", "must be > 0");
    }
    if (sc->duration_s > MARV_SIM_DURATION_MAX_S) {
        return vfail(c, "duration_s", "must be <= %.0f s", MARV_SIM_DURATION_MAX_S);
    }
    /* jackknife first: the initial gammas are checked against it */
    if (!finite_d(sc->jackknife_deg) || !(sc->jackknife_deg > 0.0) || sc->jackknife_deg > 180.0) {
        return vfail(c, "jackknife_deg", "must be in (0, 180]");
    }
    n = sc->vehicle.n_trailers;
    if (n < 1 || n > MARV_SIM_MAX_TRAILERS) {
        return vfail(c, "vehicle.n_trailers", "must be an integer in 1..%d",
                     MARV_SIM_MAX_TRAILERS);
    }
    if (check_finite(c, "initial.x_m", sc->initial.x_m) != 0 ||
        check_finite(c, "initial.y_m", sc->initial.y_m) != 0 ||
        check_finite(c, "initial.heading_deg", sc->initial.heading_deg) != 0) {
        return -1;
    }
    for (i = 1; i <= n; ++i) {
        snprintf(key, sizeof(key), "initial.gamma%d_deg", i);
        if (!finite_d(sc->initial.gamma_deg[i]) ||
            !(fabs(sc->initial.gamma_deg[i]) < sc->jackknife_deg)) {
            return vfail(c, key, "must be within +-jackknife_deg (%.17g; the chain would start "
                                 "jackknifed)", sc->jackknife_deg);
        }
    }
    mi = marv_sim_method_info_get(sc->method);
    if (mi == NULL) {
        return vfail(c, "method", "invalid method id %d", (int)sc->method);
    }
    if (sc->sensors != MARV_SIM_SENSORS_IDEAL && sc->sensors != MARV_SIM_SENSORS_ENCODERS) {
        return vfail(c, "sensors", "invalid sensor mode");
    }
    if (sc->u_limit_enabled && check_pos(c, "limits.u_mps", sc->u_limit_mps) != 0) {
        return -1;
    }
    if (sc->w_limit_enabled && check_pos(c, "limits.w_dps", sc->w_limit_dps) != 0) {
        return -1;
    }
    if ((double)sc->seed > SEED_MAX) {
        return vfail(c, "seed", "must be an integer in 0..2^53");
    }
    /* vehicle */
    for (i = 1; i <= n; ++i) {
        snprintf(key, sizeof(key), "vehicle.L_m[%d]", i - 1);
        if (check_pos(c, key, sc->vehicle.L[i]) != 0) {
            return -1;
        }
    }
    if (check_nonneg(c, "vehicle.L0_m", sc->vehicle.Lh[0]) != 0) {
        return -1;
    }
    for (i = 1; i < n; ++i) {
        snprintf(key, sizeof(key), "vehicle.Lh_m[%d]", i - 1);
        if (check_nonneg(c, key, sc->vehicle.Lh[i]) != 0) {
            return -1;
        }
    }
    if (check_nonneg(c, "vehicle.b_m", sc->vehicle.b_m) != 0 ||
        check_pos(c, "vehicle.track_m", sc->vehicle.track_m) != 0 ||
        check_pos(c, "vehicle.wheel_radius_m", sc->vehicle.wheel_radius_m) != 0) {
        return -1;
    }
    for (i = 0; i < 6; ++i) {
        snprintf(key, sizeof(key), "vehicle.theta[%d]", i);
        if (i < 2) {
            if (!finite_d(sc->vehicle.theta[i]) || !(sc->vehicle.theta[i] > 0.0)) {
                return vfail(c, key, "must be > 0 (theta%d divides eq. 12)", i + 1);
            }
        } else if (check_finite(c, key, sc->vehicle.theta[i]) != 0) {
            return -1;
        }
    }
    /* gains */
    if (check_pos(c, "gains.K1", sc->gains.K1) != 0 || check_pos(c, "gains.K2", sc->gains.K2) != 0 ||
        check_pos(c, "gains.ku", sc->gains.ku) != 0 || check_pos(c, "gains.kw", sc->gains.kw) != 0 ||
        check_nonneg(c, "gains.lambda_K1", sc->gains.lambda_K1) != 0 ||
        check_nonneg(c, "gains.lambda_ku", sc->gains.lambda_ku) != 0 ||
        check_nonneg(c, "gains.lambda_kw", sc->gains.lambda_kw) != 0) {
        return -1;
    }
    if ((unsigned)sc->gains.gain_unit >= COUNT_OF(unit_names)) {
        return vfail(c, "gains.gain_unit", "invalid value");
    }
    if ((unsigned)sc->gains.gain_sign >= COUNT_OF(sign_names)) {
        return vfail(c, "gains.gain_sign", "invalid value");
    }
    if ((unsigned)sc->gains.gain_update >= COUNT_OF(update_names)) {
        return vfail(c, "gains.gain_update", "invalid value");
    }
    if ((unsigned)sc->gains.gain_input >= COUNT_OF(input_names)) {
        return vfail(c, "gains.gain_input", "invalid value");
    }
    if ((mi->pinned & MARV_SIM_PIN_UNIT) != 0u && sc->gains.gain_unit != mi->unit) {
        return vfail(c, "gains.gain_unit", "method \"%s\" requires \"%s\"", mi->name,
                     unit_names[mi->unit]);
    }
    if ((mi->pinned & MARV_SIM_PIN_SIGN) != 0u && sc->gains.gain_sign != mi->sign) {
        return vfail(c, "gains.gain_sign", "method \"%s\" requires \"%s\"", mi->name,
                     sign_names[mi->sign]);
    }
    if ((mi->pinned & MARV_SIM_PIN_UPDATE) != 0u && sc->gains.gain_update != mi->update) {
        return vfail(c, "gains.gain_update", "method \"%s\" requires \"%s\"", mi->name,
                     update_names[mi->update]);
    }
    /* sim */
    if (!finite_d(sc->rk4_dt_s) || !(sc->rk4_dt_s > 0.0) || sc->rk4_dt_s > 0.1) {
        return vfail(c, "sim.rk4_dt_s", "must be in (0, 0.1] s");
    }
    if (!finite_d(sc->control_dt_s) || !(sc->control_dt_s >= sc->rk4_dt_s) ||
        sc->control_dt_s > 10.0) {
        return vfail(c, "sim.control_dt_s", "must be in [sim.rk4_dt_s, 10] s");
    }
    {
        double r = sc->control_dt_s / sc->rk4_dt_s;
        if (fabs(r - floor(r + 0.5)) > 1e-6 * r) {
            return vfail(c, "sim.control_dt_s", "must be an integer multiple of sim.rk4_dt_s");
        }
    }
    if ((unsigned)sc->saturation >= COUNT_OF(saturation_names)) {
        return vfail(c, "saturation", "invalid value");
    }
    if (check_nonneg(c, "noise.hitch_counts_std", sc->hitch_noise_counts_std) != 0) {
        return -1;
    }
    if (sc->hitch_noise_counts_std > 0.0 && sc->sensors != MARV_SIM_SENSORS_ENCODERS) {
        return vfail(c, "noise.hitch_counts_std", "> 0 needs \"sensors\": \"encoders\"");
    }
    if (sc->wheel_ticks_per_rev < 1u) {
        return vfail(c, "encoders.wheel_ticks_per_rev", "must be >= 1");
    }
    if (sc->hitch_counts_per_rev < 2u || (double)sc->hitch_counts_per_rev > HITCH_RES_MAX) {
        return vfail(c, "encoders.hitch_counts_per_rev", "must be in 2..16777216");
    }
    for (i = 1; i <= n; ++i) {
        snprintf(key, sizeof(key), "encoders.hitch_offset_deg[%d]", i - 1);
        if (check_finite(c, key, sc->hitch_offset_deg[i]) != 0) {
            return -1;
        }
    }
    return 0;
}

int marv_sim_scenario_validate(const marv_sim_scenario *sc, const char *prefix, char *err,
                               size_t errlen)
{
    ctx c;
    ctx_init(&c, NULL, prefix, err, errlen);
    if (sc == NULL) {
        cerr(&c, "NULL scenario");
        return MARV_SIM_SCENARIO_E_INVALID;
    }
    return validate_ctx(&c, sc) == 0 ? 0 : MARV_SIM_SCENARIO_E_INVALID;
}

/* ------------------------------------------------------------------------------------------ */
/* Top level                                                                                  */

void marv_sim_scenario_set_free(marv_sim_scenario_set *set)
{
    if (set == NULL) {
        return;
    }
    free(set->cases);
    set->cases = NULL;
    set->count = 0;
}

static int parse_one(ctx *c, const marv_json_value *v, marv_sim_scenario *sc)
{
    if (parse_scenario(c, v, sc) != 0) {
        return -1;
    }
    return validate_ctx(c, sc);
}

int marv_sim_scenario_parse(const char *text, size_t len, const char *source,
                            marv_sim_scenario_set *out, char *err, size_t errlen)
{
    marv_json_error jerr;
    marv_json_value *root;
    const marv_json_value *cases;
    ctx c;
    int rc = 0;
    size_t i, j;

    ctx_init(&c, source, NULL, err, errlen);
    if (out == NULL) {
        cerr(&c, "NULL output");
        return MARV_SIM_SCENARIO_E_INVALID;
    }
    out->cases = NULL;
    out->count = 0;
    root = marv_json_parse(text, len, &jerr);
    if (root == NULL) {
        if (jerr.line == 0) {
            cerr(&c, "%s", jerr.message);
            return MARV_SIM_SCENARIO_E_NOMEM;
        }
        if (err != NULL && errlen > 0) {
            snprintf(err, errlen, "scenario error: %s%s%d:%d: %s",
                     source != NULL ? source : "", source != NULL ? ":" : "", jerr.line,
                     jerr.col, jerr.message);
        }
        return MARV_SIM_SCENARIO_E_SYNTAX;
    }
    if (root->type != MARV_JSON_OBJECT) {
        cerr(&c, "must be an object (a scenario or {\"cases\": [...]}), got %s", tname(root));
        marv_json_free(root);
        return MARV_SIM_SCENARIO_E_INVALID;
    }
    cases = marv_json_get(root, "cases");
    if (cases == NULL) {
        out->cases = (marv_sim_scenario *)calloc(1, sizeof(*out->cases));
        if (out->cases == NULL) {
            cerr(&c, "out of memory");
            marv_json_free(root);
            return MARV_SIM_SCENARIO_E_NOMEM;
        }
        out->count = 1;
        if (parse_one(&c, root, &out->cases[0]) != 0) {
            rc = MARV_SIM_SCENARIO_E_INVALID;
        }
    } else {
        if (root->u.object.count != 1) {
            for (i = 0; i < root->u.object.count; ++i) {
                const marv_json_member *m = &root->u.object.members[i];
                if (!(m->key_len == 5 && memcmp(m->key, "cases", 5) == 0)) {
                    push_keyn(&c, m->key, m->key_len);
                    cerr(&c, "not allowed next to \"cases\" (a file holds one scenario or "
                             "{\"cases\": [...]})");
                    break;
                }
            }
            marv_json_free(root);
            return MARV_SIM_SCENARIO_E_INVALID;
        }
        push_key(&c, "cases");
        if (cases->type != MARV_JSON_ARRAY || cases->u.array.count == 0) {
            cerr(&c, "must be a non-empty array of scenarios (got %s%s)", tname(cases),
                 cases->type == MARV_JSON_ARRAY ? ", empty" : "");
            marv_json_free(root);
            return MARV_SIM_SCENARIO_E_INVALID;
        }
        pop(&c, 0);
        out->cases = (marv_sim_scenario *)calloc(cases->u.array.count, sizeof(*out->cases));
        if (out->cases == NULL) {
            cerr(&c, "out of memory");
            marv_json_free(root);
            return MARV_SIM_SCENARIO_E_NOMEM;
        }
        out->count = cases->u.array.count;
        for (i = 0; i < out->count && rc == 0; ++i) {
            char pre[48];
            snprintf(pre, sizeof(pre), "cases[%lu]", (unsigned long)i);
            pop(&c, 0);
            path_append(&c, pre, strlen(pre));
            if (parse_one(&c, cases->u.array.items[i], &out->cases[i]) != 0) {
                rc = MARV_SIM_SCENARIO_E_INVALID;
                break;
            }
            for (j = 0; j < i; ++j) {
                if (strcmp(out->cases[j].name, out->cases[i].name) == 0) {
                    push_key(&c, "name");
                    cerr(&c, "duplicate of cases[%lu].name (\"%s\")", (unsigned long)j,
                         out->cases[i].name);
                    rc = MARV_SIM_SCENARIO_E_INVALID;
                    break;
                }
            }
        }
    }
    marv_json_free(root);
    if (rc != 0) {
        marv_sim_scenario_set_free(out);
    }
    return rc;
}

int marv_sim_scenario_load_file(const char *filename, marv_sim_scenario_set *out, char *err,
                                size_t errlen)
{
    FILE *f;
    char *buf = NULL;
    size_t len = 0, cap = 0;
    int rc;
    if (out != NULL) {
        out->cases = NULL;
        out->count = 0;
    }
    if (filename == NULL) {
        if (err != NULL && errlen > 0) {
            snprintf(err, errlen, "scenario error: no file name");
        }
        return MARV_SIM_SCENARIO_E_IO;
    }
    f = fopen(filename, "rb");
    if (f == NULL) {
        if (err != NULL && errlen > 0) {
            snprintf(err, errlen, "scenario error: %s: cannot open: %s", filename,
                     strerror(errno));
        }
        return MARV_SIM_SCENARIO_E_IO;
    }
    for (;;) {
        size_t got;
        if (len == cap) {
            size_t nc = cap != 0 ? cap * 2 : 4096;
            char *nb;
            if (nc > FILE_MAX_BYTES) {
                if (err != NULL && errlen > 0) {
                    snprintf(err, errlen, "scenario error: %s: file larger than %u bytes",
                             filename, FILE_MAX_BYTES);
                }
                free(buf);
                fclose(f);
                return MARV_SIM_SCENARIO_E_IO;
            }
            nb = (char *)realloc(buf, nc);
            if (nb == NULL) {
                free(buf);
                fclose(f);
                if (err != NULL && errlen > 0) {
                    snprintf(err, errlen, "scenario error: %s: out of memory", filename);
                }
                return MARV_SIM_SCENARIO_E_NOMEM;
            }
            buf = nb;
            cap = nc;
        }
        got = fread(buf + len, 1, cap - len, f);
        len += got;
        if (got == 0) {
            break;
        }
    }
    if (ferror(f)) {
        if (err != NULL && errlen > 0) {
            snprintf(err, errlen, "scenario error: %s: read error", filename);
        }
        free(buf);
        fclose(f);
        return MARV_SIM_SCENARIO_E_IO;
    }
    fclose(f);
    rc = marv_sim_scenario_parse(buf, len, filename, out, err, errlen);
    free(buf);
    return rc;
}

/* ------------------------------------------------------------------------------------------ */
/* Canonical JSON                                                                             */

typedef struct {
    char *buf;
    size_t len, cap;
    int oom;
} wbuf;

static void wput(wbuf *w, const char *fmt, ...)
{
    va_list ap;
    int n;
    if (w->oom) {
        return;
    }
    for (;;) {
        size_t room = w->cap - w->len;
        va_start(ap, fmt);
        n = vsnprintf(w->buf != NULL ? w->buf + w->len : NULL, room, fmt, ap);
        va_end(ap);
        if (n < 0) {
            w->oom = 1;
            return;
        }
        if ((size_t)n < room) {
            w->len += (size_t)n;
            return;
        }
        {
            size_t nc = w->cap != 0 ? w->cap : 1024;
            char *nb;
            while (nc < w->len + (size_t)n + 1) {
                nc *= 2;
            }
            nb = (char *)realloc(w->buf, nc);
            if (nb == NULL) {
                w->oom = 1;
                return;
            }
            w->buf = nb;
            w->cap = nc;
        }
    }
}

/* Shortest of %.15g/%.16g/%.17g that reads back exactly. */
static void wnum(wbuf *w, double v)
{
    char b[40];
    int prec;
    const struct lconv *lc = localeconv();
    char point = (lc != NULL && lc->decimal_point != NULL && lc->decimal_point[0] != '\0')
                     ? lc->decimal_point[0]
                     : '.';
    char *q;
    for (prec = 15; prec <= 17; ++prec) {
        snprintf(b, sizeof(b), "%.*g", prec, v);
        if (strtod(b, NULL) == v) {
            break;
        }
    }
    q = strchr(b, point); /* JSON always uses '.', whatever the C locale says */
    if (q != NULL) {
        *q = '.';
    }
    wput(w, "%s", b);
}

static void wkey_num(wbuf *w, const char *key, double v, int comma)
{
    wput(w, "%s\"%s\":", comma ? "," : "", key);
    wnum(w, v);
}

static void wnum_array(wbuf *w, const double *v, int n)
{
    int i;
    wput(w, "[");
    for (i = 0; i < n; ++i) {
        if (i > 0) {
            wput(w, ",");
        }
        wnum(w, v[i]);
    }
    wput(w, "]");
}

char *marv_sim_scenario_to_json(const marv_sim_scenario *sc)
{
    wbuf w = {NULL, 0, 0, 0};
    const marv_sim_method_info *mi;
    int i, n;
    if (sc == NULL) {
        return NULL;
    }
    n = sc->vehicle.n_trailers;
    if (n < 1) {
        n = 1;
    }
    if (n > MARV_SIM_MAX_TRAILERS) {
        n = MARV_SIM_MAX_TRAILERS;
    }
    mi = marv_sim_method_info_get(sc->method);
    wput(&w, "{\"name\":\"");
    for (i = 0; sc->name[i] != '\0' && i < MARV_SIM_SCENARIO_NAME_MAX; ++i) {
        unsigned char ch = (unsigned char)sc->name[i];
        if (ch == '"' || ch == '\\') {
            wput(&w, "\\%c", (char)ch);
        } else if (ch < 0x20u) {
            wput(&w, "\\u%04x", (unsigned)ch);
        } else {
            wput(&w, "%c", (char)ch);
        }
    }
    wput(&w, "\",\"path\":{\"type\":\"%s\"", marv_sim_path_type_name(sc->path.type));
    switch (sc->path.type) {
    case MARV_SIM_PATH_LEMNISCATE:
        wkey_num(&w, "a_m", sc->path.a_m, 1);
        break;
    case MARV_SIM_PATH_CIRCLE:
        wkey_num(&w, "r_m", sc->path.r_m, 1);
        break;
    case MARV_SIM_PATH_LINE:
        wkey_num(&w, "x0_m", sc->path.x0_m, 1);
        wkey_num(&w, "y0_m", sc->path.y0_m, 1);
        wkey_num(&w, "heading_deg", sc->path.heading_deg, 1);
        break;
    case MARV_SIM_PATH_POLYLINE:
        wput(&w, ",\"points\":[");
        for (i = 0; i < sc->path.n_points && i < MARV_SIM_POLYLINE_MAX; ++i) {
            wput(&w, "%s", i > 0 ? "," : "");
            wnum_array(&w, sc->path.points[i], 2);
        }
        wput(&w, "]");
        break;
    default:
        break;
    }
    wput(&w, "}");
    wkey_num(&w, "speed_mps", sc->speed_mps, 1);
    wkey_num(&w, "duration_s", sc->duration_s, 1);
    wput(&w, ",\"initial\":{");
    wkey_num(&w, "x_m", sc->initial.x_m, 0);
    wkey_num(&w, "y_m", sc->initial.y_m, 1);
    wkey_num(&w, "heading_deg", sc->initial.heading_deg, 1);
    for (i = 1; i <= n; ++i) {
        char key[24];
        snprintf(key, sizeof(key), "gamma%d_deg", i);
        wkey_num(&w, key, sc->initial.gamma_deg[i], 1);
    }
    wput(&w, "},\"method\":\"%s\"", mi != NULL ? mi->name : "unknown");
    wput(&w, ",\"sensors\":\"%s\"", marv_sim_sensor_mode_name(sc->sensors));
    wput(&w, ",\"limits\":{\"u_mps\":");
    if (sc->u_limit_enabled) {
        wnum(&w, sc->u_limit_mps);
    } else {
        wput(&w, "null");
    }
    wput(&w, ",\"w_dps\":");
    if (sc->w_limit_enabled) {
        wnum(&w, sc->w_limit_dps);
    } else {
        wput(&w, "null");
    }
    wput(&w, "},\"seed\":%.0f", (double)sc->seed);
    wput(&w, ",\"vehicle\":{\"n_trailers\":%d", n);
    wkey_num(&w, "L0_m", sc->vehicle.Lh[0], 1);
    wput(&w, ",\"L_m\":");
    wnum_array(&w, &sc->vehicle.L[1], n);
    wput(&w, ",\"Lh_m\":");
    wnum_array(&w, &sc->vehicle.Lh[1], n - 1);
    wkey_num(&w, "b_m", sc->vehicle.b_m, 1);
    wkey_num(&w, "track_m", sc->vehicle.track_m, 1);
    wkey_num(&w, "wheel_radius_m", sc->vehicle.wheel_radius_m, 1);
    wput(&w, ",\"theta\":");
    wnum_array(&w, sc->vehicle.theta, 6);
    wput(&w, "},\"gains\":{");
    wkey_num(&w, "K1", sc->gains.K1, 0);
    wkey_num(&w, "K2", sc->gains.K2, 1);
    wkey_num(&w, "ku", sc->gains.ku, 1);
    wkey_num(&w, "kw", sc->gains.kw, 1);
    wkey_num(&w, "lambda_K1", sc->gains.lambda_K1, 1);
    wkey_num(&w, "lambda_ku", sc->gains.lambda_ku, 1);
    wkey_num(&w, "lambda_kw", sc->gains.lambda_kw, 1);
    wput(&w, ",\"gain_unit\":\"%s\",\"gain_sign\":\"%s\",\"gain_update\":\"%s\","
             "\"gain_input\":\"%s\"}",
         (unsigned)sc->gains.gain_unit < COUNT_OF(unit_names) ? unit_names[sc->gains.gain_unit]
                                                              : "unknown",
         (unsigned)sc->gains.gain_sign < COUNT_OF(sign_names) ? sign_names[sc->gains.gain_sign]
                                                              : "unknown",
         (unsigned)sc->gains.gain_update < COUNT_OF(update_names)
             ? update_names[sc->gains.gain_update]
             : "unknown",
         (unsigned)sc->gains.gain_input < COUNT_OF(input_names) ? input_names[sc->gains.gain_input]
                                                                : "unknown");
    wput(&w, ",\"sim\":{");
    wkey_num(&w, "rk4_dt_s", sc->rk4_dt_s, 0);
    wkey_num(&w, "control_dt_s", sc->control_dt_s, 1);
    wput(&w, "},\"saturation\":\"%s\"", marv_sim_saturation_name(sc->saturation));
    wkey_num(&w, "jackknife_deg", sc->jackknife_deg, 1);
    wput(&w, ",\"noise\":{");
    wkey_num(&w, "hitch_counts_std", sc->hitch_noise_counts_std, 0);
    wput(&w, "},\"encoders\":{\"wheel_ticks_per_rev\":%lu,\"hitch_counts_per_rev\":%lu",
         (unsigned long)sc->wheel_ticks_per_rev, (unsigned long)sc->hitch_counts_per_rev);
    wput(&w, ",\"hitch_offset_deg\":");
    wnum_array(&w, &sc->hitch_offset_deg[1], n);
    wput(&w, "}}");
    if (w.oom) {
        free(w.buf);
        return NULL;
    }
    return w.buf;
}

int marv_sim_scenario_describe(const marv_sim_scenario *sc, char *buf, size_t n)
{
    char path[96];
    const marv_sim_method_info *mi;
    if (sc == NULL || buf == NULL) {
        return -1;
    }
    switch (sc->path.type) {
    case MARV_SIM_PATH_LEMNISCATE:
        snprintf(path, sizeof(path), "lemniscate a=%.2f m", sc->path.a_m);
        break;
    case MARV_SIM_PATH_CIRCLE:
        snprintf(path, sizeof(path), "circle r=%.2f m", sc->path.r_m);
        break;
    case MARV_SIM_PATH_LINE:
        snprintf(path, sizeof(path), "line through (%.2f, %.2f) m heading %.1f deg",
                 sc->path.x0_m, sc->path.y0_m, sc->path.heading_deg);
        break;
    case MARV_SIM_PATH_POLYLINE:
        snprintf(path, sizeof(path), "polyline %d points", sc->path.n_points);
        break;
    default:
        snprintf(path, sizeof(path), "unknown path");
        break;
    }
    mi = marv_sim_method_info_get(sc->method);
    return snprintf(buf, n, "%s (%s, speed %.2f m/s, %.1f s, method %s)", sc->name, path,
                    sc->speed_mps, sc->duration_s, mi != NULL ? mi->name : "unknown");
}

/* ------------------------------------------------------------------------------------------ */
/* Scenario -> plant / sensors                                                                */

int marv_sim_scenario_plant_params(const marv_sim_scenario *sc, marv_sim_plant_params *p)
{
    int i, n;
    if (sc == NULL || p == NULL) {
        return MARV_SIM_E_NULL;
    }
    n = sc->vehicle.n_trailers;
    marv_sim_plant_params_default_n(p, n);
    p->n_trailers = n;
    for (i = 0; i < 6; ++i) {
        p->theta[i] = sc->vehicle.theta[i];
    }
    for (i = 0; i < MARV_SIM_MAX_ELEMENTS; ++i) {
        p->L[i] = sc->vehicle.L[i];
        p->Lh[i] = sc->vehicle.Lh[i];
    }
    p->b = sc->vehicle.b_m;
    p->track = sc->vehicle.track_m;
    p->wheel_radius = sc->vehicle.wheel_radius_m;
    p->u_limit_enabled = sc->u_limit_enabled;
    p->u_limit = sc->u_limit_mps;
    p->w_limit_enabled = sc->w_limit_enabled;
    p->w_limit = sc->w_limit_dps * MARV_SIM_DEG2RAD;
    p->rk4_dt = sc->rk4_dt_s;
    p->jackknife_threshold = sc->jackknife_deg * MARV_SIM_DEG2RAD;
    return marv_sim_plant_params_validate(p);
}

int marv_sim_scenario_sensor_params(const marv_sim_scenario *sc, marv_sim_sensor_params *p)
{
    int i;
    if (sc == NULL || p == NULL) {
        return MARV_SIM_E_NULL;
    }
    marv_sim_sensor_params_default(p);
    p->mode = sc->sensors;
    p->wheel_ticks_per_rev = sc->wheel_ticks_per_rev;
    p->hitch_counts_per_rev = sc->hitch_counts_per_rev;
    for (i = 1; i <= sc->vehicle.n_trailers && i < MARV_SIM_MAX_ELEMENTS; ++i) {
        p->hitch_offset[i] = sc->hitch_offset_deg[i] * MARV_SIM_DEG2RAD;
    }
    p->hitch_noise_std = sc->hitch_noise_counts_std;
    p->seed = sc->seed;
    return marv_sim_sensor_params_validate(p);
}

int marv_sim_scenario_apply_initial(const marv_sim_scenario *sc, marv_sim_plant *pl)
{
    double g[MARV_SIM_MAX_ELEMENTS];
    int i;
    if (sc == NULL || pl == NULL) {
        return MARV_SIM_E_NULL;
    }
    for (i = 0; i < MARV_SIM_MAX_ELEMENTS; ++i) {
        g[i] = sc->initial.gamma_deg[i] * MARV_SIM_DEG2RAD;
    }
    return marv_sim_plant_set_from_control_point(pl, sc->initial.x_m, sc->initial.y_m,
                                                 sc->initial.heading_deg * MARV_SIM_DEG2RAD, g);
}
