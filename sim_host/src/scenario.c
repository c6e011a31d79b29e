/* Scenario files: JSON -> marv_sim_scenario (a mission, parsed by the mission module, plus
 * the simulator-only keys parsed here), validation, canonical JSON. See scenario.h. */
#include "marv_sim/scenario.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "marv_mission/arena.h"
#include "marv_mission/io.h"
#include "marv_mission/json.h"

#define SEED_MAX 9007199254740992.0 /* 2^53: exactly representable in JSON numbers */
#define COUNT_OF(a) (sizeof(a) / sizeof((a)[0]))

/* the per-trailer arrays of the mission and of the plant have the same size */
typedef char marv_sim_scenario_sizes_agree[(MARV_SIM_MAX_ELEMENTS == MARV_MISSION_MAX_ELEMENTS)
                                               ? 1
                                               : -1];

static const char *const sensor_names[] = {"ideal", "encoders"};

const char *marv_sim_sensor_mode_name(marv_sim_sensor_mode m)
{
    return (unsigned)m < COUNT_OF(sensor_names) ? sensor_names[m] : "unknown";
}

/* ------------------------------------------------------------------------------------------ */
/* Defaults                                                                                   */

void marv_sim_scenario_default(marv_sim_scenario *sc)
{
    int i;
    if (sc == NULL) {
        return;
    }
    memset(sc, 0, sizeof(*sc));
    marv_mission_default(&sc->mission);
    sc->sensors = MARV_SIM_SENSORS_IDEAL;
    sc->seed = 1u;
    for (i = 0; i < 6; ++i) {
        sc->plant_theta[i] = sc->mission.vehicle.model_theta[i];
    }
    sc->rk4_dt_s = 0.001;
    sc->jackknife_deg = MARV_MISSION_JACKKNIFE_DEFAULT_DEG;
    sc->hitch_noise_counts_std = 0.0;
    marv_sim_faults_default(&sc->faults);
}

/* ------------------------------------------------------------------------------------------ */
/* "faults" (docs/faults.md): {"seed": N, "inject": [SPEC | {"kind": K, KEY: VALUE, ...}]}    */

/* One entry of "inject" as the spec text of the command line. */
static int fault_entry_spec(marv_mission_reader *c, const marv_json_value *e, char *spec,
                            size_t n)
{
    size_t used = 0, k;
    const marv_json_value *kind = NULL;
    if (e->type == MARV_JSON_STRING) {
        if (e->u.string.len >= n || strlen(e->u.string.s) != e->u.string.len) {
            marv_mission_rd_error(c, "must be a fault spec of at most %zu characters", n - 1u);
            return -1;
        }
        memcpy(spec, e->u.string.s, e->u.string.len + 1u);
        return 0;
    }
    if (e->type != MARV_JSON_OBJECT) {
        marv_mission_rd_error(c, "must be a fault spec string or an object with \"kind\" (got %s)",
                              marv_json_type_name(e->type));
        return -1;
    }
    if (marv_mission_rd_string(c, e, "kind", 1, &kind) < 0) {
        return -1;
    }
    used = (size_t)snprintf(spec, n, "%s", kind->u.string.s);
    for (k = 0; k < e->u.object.count && used < n; ++k) {
        const marv_json_member *m = &e->u.object.members[k];
        const marv_json_value *v = m->value;
        int w;
        if (strcmp(m->key, "kind") == 0) {
            continue;
        }
        if (v->type == MARV_JSON_NUMBER) {
            char num[32];
            int prec;
            for (prec = 15; prec <= 17; ++prec) {
                snprintf(num, sizeof(num), "%.*g", prec, v->u.number);
                if (strtod(num, NULL) == v->u.number) {
                    break;
                }
            }
            w = snprintf(spec + used, n - used, "%c%s=%s", used == strlen(kind->u.string.s) ? ':' : ',',
                         m->key, num);
        } else if (v->type == MARV_JSON_STRING && strpbrk(v->u.string.s, ",:=") == NULL &&
                   strpbrk(m->key, ",:=") == NULL) {
            w = snprintf(spec + used, n - used, "%c%s=%s", used == strlen(kind->u.string.s) ? ':' : ',',
                         m->key, v->u.string.s);
        } else {
            size_t mark = marv_mission_rd_push_key(c, m->key);
            marv_mission_rd_error(c, "must be a number or a word (got %s)",
                                  marv_json_type_name(v->type));
            marv_mission_rd_pop(c, mark);
            return -1;
        }
        if (w < 0) {
            break;
        }
        used += (size_t)w;
    }
    if (used >= n) {
        marv_mission_rd_error(c, "too long for a fault spec");
        return -1;
    }
    return 0;
}

static int parse_faults(marv_mission_reader *c, const marv_json_value *v, marv_sim_scenario *sc)
{
    static const char *const keys[] = {"seed", "inject"};
    const marv_json_value *list = NULL;
    size_t s, i;
    double d = 0.0;
    int rc;
    if (marv_mission_rd_need_object(c, v) != 0 ||
        marv_mission_rd_check_keys(c, v, keys, COUNT_OF(keys)) != 0) {
        return -1;
    }
    rc = marv_mission_rd_integer(c, v, "seed", 0.0, SEED_MAX, &d);
    if (rc < 0) {
        return -1;
    }
    if (rc > 0) {
        sc->faults.seed = (uint64_t)d;
    }
    rc = marv_mission_rd_member(c, v, "inject", 0, &list);
    if (rc < 0) {
        return -1;
    }
    if (rc == 0) {
        return 0;
    }
    s = marv_mission_rd_push_key(c, "inject");
    if (list->type != MARV_JSON_ARRAY) {
        marv_mission_rd_error(c, "must be an array of faults (got %s)", marv_json_type_name(list->type));
        return -1;
    }
    for (i = 0; i < list->u.array.count; ++i) {
        char spec[512], ferr[400];
        const size_t si = marv_mission_rd_push_index(c, i);
        if (fault_entry_spec(c, list->u.array.items[i], spec, sizeof(spec)) != 0) {
            return -1;
        }
        if (marv_sim_faults_add(&sc->faults, spec, ferr, sizeof(ferr)) != 0) {
            marv_mission_rd_error(c, "%s", ferr);
            return -1;
        }
        marv_mission_rd_pop(c, si);
    }
    marv_mission_rd_pop(c, s);
    return 0;
}

/* ------------------------------------------------------------------------------------------ */
/* The simulator-only keys (the mission parser has checked the key names and skipped them)   */

static int parse_sim_keys(marv_mission_reader *c, const marv_json_value *v, marv_sim_scenario *sc)
{
    const marv_json_value *sec = NULL;
    size_t s;
    int rc, e = 0, i;
    double d = 0.0;

    /* the true plant defaults to the model the compensator uses (no mismatch) */
    for (i = 0; i < 6; ++i) {
        sc->plant_theta[i] = sc->mission.vehicle.model_theta[i];
    }
    rc = marv_mission_rd_enum(c, v, "sensors", sensor_names, COUNT_OF(sensor_names), &e);
    if (rc < 0) {
        return -1;
    }
    if (rc > 0) {
        sc->sensors = (marv_sim_sensor_mode)e;
    }
    rc = marv_mission_rd_integer(c, v, "seed", 0.0, SEED_MAX, &d);
    if (rc < 0) {
        return -1;
    }
    if (rc > 0) {
        sc->seed = (uint64_t)d;
    }
    if (marv_mission_rd_member(c, v, "vehicle", 0, &sec) > 0) {
        s = marv_mission_rd_push_key(c, "vehicle");
        if (marv_mission_rd_number_array(c, sec, "theta", 6, "6", sc->plant_theta) < 0) {
            return -1;
        }
        marv_mission_rd_pop(c, s);
    }
    if (marv_mission_rd_member(c, v, "sim", 0, &sec) > 0) {
        s = marv_mission_rd_push_key(c, "sim");
        if (marv_mission_rd_number(c, sec, "rk4_dt_s", 0, &sc->rk4_dt_s) < 0) {
            return -1;
        }
        marv_mission_rd_pop(c, s);
    }
    if (marv_mission_rd_number(c, v, "jackknife_deg", 0, &sc->jackknife_deg) < 0) {
        return -1;
    }
    if (marv_mission_rd_member(c, v, "noise", 0, &sec) > 0) {
        /* an object with known keys only: the mission parser has checked that */
        s = marv_mission_rd_push_key(c, "noise");
        if (marv_mission_rd_number(c, sec, "hitch_counts_std", 0, &sc->hitch_noise_counts_std) <
            0) {
            return -1;
        }
        marv_mission_rd_pop(c, s);
    }
    return 0;
}

/* ------------------------------------------------------------------------------------------ */
/* Validation of a filled struct: the mission's checks, then the simulator's                  */

static int validate_ctx(marv_mission_reader *c, const marv_sim_scenario *sc)
{
    const marv_mission *m = &sc->mission;
    char key[64];
    int i, n;
    /* the plant's threshold and the initial gammas against it first (as before the split:
     * the supervisor's guard defaults to the same value), then the mission's checks */
    if (!isfinite(sc->jackknife_deg) || !(sc->jackknife_deg > 0.0) || sc->jackknife_deg > 180.0) {
        return marv_mission_rd_fail(c, "jackknife_deg", "must be in (0, 180]");
    }
    n = m->vehicle.n_trailers;
    for (i = 1; i <= n && i < MARV_SIM_MAX_ELEMENTS; ++i) {
        snprintf(key, sizeof(key), "initial.gamma%d_deg", i);
        if (!(fabs(m->initial.gamma_deg[i]) < sc->jackknife_deg)) {
            return marv_mission_rd_fail(c, key, "must be within +-jackknife_deg (%.17g; the "
                                                "chain would start jackknifed)",
                                        sc->jackknife_deg);
        }
    }
    /* the plant's step, and the control period against it (the simulator's rules; the
     * mission checks the period itself next: a whole number of milliseconds, at most 10 s) */
    if (!isfinite(sc->rk4_dt_s) || !(sc->rk4_dt_s > 0.0) || sc->rk4_dt_s > 0.1) {
        return marv_mission_rd_fail(c, "sim.rk4_dt_s", "must be in (0, 0.1] s");
    }
    if (!(m->control_dt_s >= sc->rk4_dt_s) || !(m->control_dt_s <= 10.0)) {
        return marv_mission_rd_fail(c, "sim.control_dt_s", "must be in [sim.rk4_dt_s, 10] s");
    }
    {
        double r = m->control_dt_s / sc->rk4_dt_s;
        if (fabs(r - floor(r + 0.5)) > 1e-6 * r) {
            return marv_mission_rd_fail(c, "sim.control_dt_s",
                                        "must be an integer multiple of sim.rk4_dt_s");
        }
    }
    if (marv_mission_check(c, m) != 0) {
        return -1;
    }
    if (sc->sensors != MARV_SIM_SENSORS_IDEAL && sc->sensors != MARV_SIM_SENSORS_ENCODERS) {
        return marv_mission_rd_fail(c, "sensors", "invalid sensor mode");
    }
    if ((double)sc->seed > SEED_MAX) {
        return marv_mission_rd_fail(c, "seed", "must be an integer in 0..2^53");
    }
    for (i = 0; i < 6; ++i) {
        snprintf(key, sizeof(key), "vehicle.theta[%d]", i);
        if (i < 2) {
            if (!isfinite(sc->plant_theta[i]) || !(sc->plant_theta[i] > 0.0)) {
                return marv_mission_rd_fail(c, key, "must be > 0 (theta%d divides eq. 12)", i + 1);
            }
        } else if (!isfinite(sc->plant_theta[i])) {
            return marv_mission_rd_fail(c, key, "must be a finite number");
        }
    }
    if (!isfinite(sc->hitch_noise_counts_std) || !(sc->hitch_noise_counts_std >= 0.0)) {
        return marv_mission_rd_fail(c, "noise.hitch_counts_std", "must be >= 0");
    }
    if (sc->hitch_noise_counts_std > 0.0 && sc->sensors != MARV_SIM_SENSORS_ENCODERS) {
        return marv_mission_rd_fail(c, "noise.hitch_counts_std",
                                    "> 0 needs \"sensors\": \"encoders\"");
    }
    if (sc->faults.n < 0 || sc->faults.n > MARV_SIM_FAULTS_MAX) {
        return marv_mission_rd_fail(c, "faults.inject", "at most %d faults", MARV_SIM_FAULTS_MAX);
    }
    {
        char ferr[400];
        if (marv_sim_faults_check(&sc->faults, 1, m->vehicle.n_trailers, ferr, sizeof(ferr)) != 0) {
            return marv_mission_rd_fail(c, "faults.inject", "%s", ferr);
        }
    }
    return 0;
}

int marv_sim_scenario_validate(const marv_sim_scenario *sc, const char *prefix, char *err,
                               size_t errlen)
{
    marv_mission_reader c;
    marv_mission_rd_init(&c, NULL, prefix, err, errlen);
    if (sc == NULL) {
        marv_mission_rd_error(&c, "NULL scenario");
        return MARV_SIM_SCENARIO_E_INVALID;
    }
    return validate_ctx(&c, sc) == 0 ? 0 : MARV_SIM_SCENARIO_E_INVALID;
}

/* ------------------------------------------------------------------------------------------ */
/* Top level: the mission loader's document level (firmware/mission, no heap) in an arena of  */
/* the simulator's own. sim_host is no firmware: the arena is malloc'ed here, sized from the   */
/* text and doubled while the parser says it is too small (up to ARENA_MAX), then the cases    */
/* are copied out and the arena freed.                                                         */

/* A first try: a sweep's cases file needs about 8.4 bytes of parser memory per byte of text
 * (the tree, 4.7, and the cases, 1,176 bytes each for 325 bytes of text); the densest JSON
 * 24 ("[0,0,...]"): one more try. */
#define ARENA_PER_BYTE 16u
#define ARENA_BASE ((size_t)64u * 1024u)
/* the most the simulator gives the parser: more is "too large: needs more than N bytes" */
#define ARENA_MAX ((size_t)1u << 30)
/* the biggest file read (the file's text is read into an arena of its own first) */
#define FILE_MAX ((size_t)64u * 1024u * 1024u)

void marv_sim_scenario_set_free(marv_sim_scenario_set *set)
{
    if (set == NULL) {
        return;
    }
    free(set->cases);
    set->cases = NULL;
    set->count = 0;
}

static int parse_one(marv_mission_reader *c, const marv_json_value *v, void *out)
{
    marv_sim_scenario *sc = (marv_sim_scenario *)out;
    const marv_json_value *fv = NULL;
    marv_json_value view;
    marv_json_member *kept = NULL;
    int rc;
    marv_sim_scenario_default(sc);
    view = *v;
    if (v->type == MARV_JSON_OBJECT) {
        /* "faults" is the simulator's: the mission parser sees the case without it (the
         * robot's loader does not know the key: docs/faults.md) */
        size_t k, n = 0;
        for (k = 0; k < v->u.object.count; ++k) {
            if (strcmp(v->u.object.members[k].key, "faults") == 0) {
                fv = v->u.object.members[k].value;
            }
        }
        if (fv != NULL) {
            kept = (marv_json_member *)malloc(v->u.object.count * sizeof(*kept));
            if (kept == NULL) {
                marv_mission_rd_error(c, "out of memory");
                return -1;
            }
            for (k = 0; k < v->u.object.count; ++k) {
                if (v->u.object.members[k].value != fv) {
                    kept[n++] = v->u.object.members[k];
                }
            }
            view.u.object.members = kept;
            view.u.object.count = n;
        }
    }
    rc = marv_mission_parse_case(c, &view, &sc->mission) != 0 || parse_sim_keys(c, &view, sc) != 0
             ? -1
             : 0;
    free(kept);
    if (rc == 0 && fv != NULL) {
        const size_t s = marv_mission_rd_push_key(c, "faults");
        rc = parse_faults(c, fv, sc);
        if (rc == 0) {
            marv_mission_rd_pop(c, s);
        }
    }
    if (rc != 0) {
        return -1;
    }
    return validate_ctx(c, sc);
}

static const char *name_of(const void *p)
{
    return ((const marv_sim_scenario *)p)->mission.name;
}

static int out_of_memory(const char *source, char *err, size_t errlen)
{
    if (err != NULL && errlen > 0) {
        snprintf(err, errlen, "scenario error: %s%sout of memory", source != NULL ? source : "",
                 source != NULL ? ": " : "");
    }
    return MARV_SIM_SCENARIO_E_NOMEM;
}

int marv_sim_scenario_parse(const char *text, size_t len, const char *source,
                            marv_sim_scenario_set *out, char *err, size_t errlen)
{
    size_t cap;
    if (out == NULL) {
        if (err != NULL && errlen > 0) {
            snprintf(err, errlen, "scenario error: (top level): NULL output");
        }
        return MARV_SIM_SCENARIO_E_INVALID;
    }
    out->cases = NULL;
    out->count = 0;
    cap = len < (ARENA_MAX - ARENA_BASE) / ARENA_PER_BYTE ? ARENA_BASE + ARENA_PER_BYTE * len
                                                           : ARENA_MAX;
    for (;;) {
        marv_arena arena;
        void *cases = NULL;
        size_t count = 0;
        int rc;
        void *mem = malloc(cap);
        if (mem == NULL) {
            return out_of_memory(source, err, errlen);
        }
        marv_arena_init(&arena, mem, cap);
        rc = marv_mission_parse_document(text, len, source, &arena, sizeof(marv_sim_scenario),
                                         parse_one, name_of, &cases, &count, err, errlen);
        if (rc == 0) {
            out->cases = (marv_sim_scenario *)malloc(count * sizeof(marv_sim_scenario));
            if (out->cases == NULL) {
                free(mem);
                return out_of_memory(source, err, errlen);
            }
            memcpy(out->cases, cases, count * sizeof(marv_sim_scenario));
            out->count = count;
        }
        free(mem);
        if (rc != MARV_SIM_SCENARIO_E_NOMEM || cap >= ARENA_MAX) {
            return rc;
        }
        cap = cap > ARENA_MAX / 2u ? ARENA_MAX : 2u * cap;
    }
}

int marv_sim_scenario_load_file(const char *filename, marv_sim_scenario_set *out, char *err,
                                size_t errlen)
{
    size_t cap = (size_t)1u << 20;
    if (out != NULL) {
        out->cases = NULL;
        out->count = 0;
    }
    for (;;) {
        marv_arena arena;
        char *text = NULL;
        size_t len = 0;
        int rc;
        void *mem = malloc(cap);
        if (mem == NULL) {
            return out_of_memory(filename, err, errlen);
        }
        marv_arena_init(&arena, mem, cap);
        rc = marv_mission_read_file(filename, &arena, &text, &len, err, errlen);
        if (rc == 0) {
            rc = marv_sim_scenario_parse(text, len, filename, out, err, errlen);
            free(mem);
            return rc;
        }
        free(mem);
        if (rc != MARV_SIM_SCENARIO_E_NOMEM || cap > FILE_MAX) {
            return rc; /* cannot open, or bigger than FILE_MAX: "file too large (> N bytes)" */
        }
        cap = cap > FILE_MAX / 4u ? FILE_MAX + 1u : 4u * cap; /* the text and its NUL */
    }
}

/* ------------------------------------------------------------------------------------------ */
/* Canonical JSON: the mission's, with the simulator's keys at their places                   */

static void write_sim_keys(const void *ctx, marv_mission_writer *w, marv_mission_json_at at)
{
    const marv_sim_scenario *sc = (const marv_sim_scenario *)ctx;
    switch (at) {
    case MARV_MISSION_AT_SENSORS:
        marv_mission_wr_put(w, ",\"sensors\":\"%s\"", marv_sim_sensor_mode_name(sc->sensors));
        break;
    case MARV_MISSION_AT_SEED:
        marv_mission_wr_put(w, ",\"seed\":%.0f", (double)sc->seed);
        break;
    case MARV_MISSION_AT_VEHICLE_END:
        marv_mission_wr_put(w, ",\"theta\":");
        marv_mission_wr_num_array(w, sc->plant_theta, 6);
        break;
    case MARV_MISSION_AT_SIM_START:
        marv_mission_wr_key_num(w, "rk4_dt_s", sc->rk4_dt_s, 0);
        marv_mission_wr_put(w, ",");
        break;
    case MARV_MISSION_AT_JACKKNIFE:
        marv_mission_wr_key_num(w, "jackknife_deg", sc->jackknife_deg, 1);
        marv_mission_wr_put(w, ",\"noise\":{");
        marv_mission_wr_key_num(w, "hitch_counts_std", sc->hitch_noise_counts_std, 0);
        marv_mission_wr_put(w, "}");
        if (sc->faults.n > 0 || sc->faults.seed != 1u) {
            /* absent without faults: older files keep their canonical text */
            int k;
            marv_mission_wr_put(w, ",\"faults\":{\"seed\":%.0f,\"inject\":[", (double)sc->faults.seed);
            for (k = 0; k < sc->faults.n; ++k) {
                char spec[MARV_SIM_FAULT_SPEC_MAX];
                marv_sim_fault_format(&sc->faults.f[k], spec, sizeof(spec));
                marv_mission_wr_put(w, "%s", k ? "," : "");
                marv_mission_wr_str(w, spec);
            }
            marv_mission_wr_put(w, "]}");
        }
        break;
    default:
        break;
    }
}

char *marv_sim_scenario_to_json(const marv_sim_scenario *sc)
{
    marv_mission_json_options o;
    char *buf;
    if (sc == NULL) {
        return NULL;
    }
    o.hook = write_sim_keys;
    o.ctx = sc;
    o.implied_jackknife_deg = sc->jackknife_deg;
    buf = (char *)malloc(MARV_MISSION_JSON_MAX);
    if (buf != NULL && marv_mission_to_json(&sc->mission, &o, buf, MARV_MISSION_JSON_MAX) < 0) {
        free(buf);
        buf = NULL;
    }
    return buf;
}

int marv_sim_scenario_describe(const marv_sim_scenario *sc, char *buf, size_t n)
{
    if (sc == NULL || buf == NULL) {
        return -1;
    }
    return marv_mission_describe(&sc->mission, buf, n);
}

/* ------------------------------------------------------------------------------------------ */
/* Scenario -> plant / sensors                                                                */

int marv_sim_scenario_plant_params(const marv_sim_scenario *sc, marv_sim_plant_params *p)
{
    const marv_mission *m;
    int i, n;
    if (sc == NULL || p == NULL) {
        return MARV_SIM_E_NULL;
    }
    m = &sc->mission;
    n = m->vehicle.n_trailers;
    marv_sim_plant_params_default_n(p, n);
    p->n_trailers = n;
    for (i = 0; i < 6; ++i) {
        p->theta[i] = sc->plant_theta[i];
    }
    for (i = 0; i < MARV_SIM_MAX_ELEMENTS; ++i) {
        p->L[i] = m->vehicle.L[i];
        p->Lh[i] = m->vehicle.Lh[i];
    }
    p->b = m->vehicle.b_m;
    p->track = m->vehicle.track_m;
    p->wheel_radius = m->vehicle.wheel_radius_m;
    p->u_limit_enabled = m->limits.u_enabled;
    p->u_limit = m->limits.u_mps;
    p->w_limit_enabled = m->limits.w_enabled;
    p->w_limit = m->limits.w_dps * MARV_SIM_DEG2RAD;
    p->rk4_dt = sc->rk4_dt_s;
    p->jackknife_threshold = sc->jackknife_deg * MARV_SIM_DEG2RAD;
    return marv_sim_plant_params_validate(p);
}

int marv_sim_scenario_sensor_params(const marv_sim_scenario *sc, marv_sim_sensor_params *p)
{
    const marv_mission *m;
    int i;
    if (sc == NULL || p == NULL) {
        return MARV_SIM_E_NULL;
    }
    m = &sc->mission;
    marv_sim_sensor_params_default(p);
    p->mode = sc->sensors;
    p->wheel_ticks_per_rev = m->encoders.wheel_ticks_per_rev;
    p->hitch_counts_per_rev = m->encoders.hitch_counts_per_rev;
    for (i = 1; i <= m->vehicle.n_trailers && i < MARV_SIM_MAX_ELEMENTS; ++i) {
        p->hitch_offset[i] = m->encoders.hitch_offset_deg[i] * MARV_SIM_DEG2RAD;
        p->hitch_sign[i] = m->encoders.hitch_sign[i];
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
        g[i] = sc->mission.initial.gamma_deg[i] * MARV_SIM_DEG2RAD;
    }
    return marv_sim_plant_set_from_control_point(pl, sc->mission.initial.x_m,
                                                 sc->mission.initial.y_m,
                                                 sc->mission.initial.heading_deg *
                                                     MARV_SIM_DEG2RAD,
                                                 g);
}
