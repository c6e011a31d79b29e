/* libFuzzer target: the mission and scenario JSON parsers on arbitrary text: the JSON parser
 * (firmware/mission json.c, in a caller-owned arena), the mission loader (mission.c, io.c),
 * the simulator's scenario parser (sim_host scenario.c), and what an accepted file leads to:
 * the core's mission checks, a controller node initialised from it, and a short simulated run
 * (plant, sensors and controller in lockstep, sim_host batch.c).
 *
 * Invariants (a violation aborts, see fuzz_check.h):
 *  - JSON: a tree whose values have known types, positions >= 1:1, strings NUL-terminated at
 *    their length, finite numbers, no duplicate keys, depth <= MARV_JSON_MAX_DEPTH; or an
 *    error with a position inside the text and a message. A failed parse leaves the arena as
 *    it was; a success needs nothing from the top stack afterwards. The same text in a small
 *    arena (its size from the input) gives the same tree, the same syntax error, or
 *    out_of_memory - never another outcome - and never writes outside its buffer (the buffer
 *    is a heap block of exactly that size: ASan sees an overrun).
 *  - mission: marv_mission_parse() returns 0, SYNTAX (exactly when the JSON parser refuses the
 *    text) or INVALID (never NOMEM in the 4-MiB arena); an error is a "scenario error: "
 *    message, an empty set and the arena given back. Every case it accepts passes marv_mission_validate_spec(); its
 *    canonical JSON fits MARV_MISSION_JSON_MAX and parses back to a case with the same
 *    canonical JSON. marv_mission_core_check() says 0 or INVALID; after 0, the core's own
 *    mapping (marv_mission_to_params, _controller_config, _start_pose) accepts it and a node
 *    initialises with it (its sync window fitted to the period; periods of 6 ms and less are
 *    too short for a window: MARV_NODE_E_SYNC).
 *  - scenario: the scenario parser agrees with the mission parser (SYNTAX together; a scenario
 *    it accepts is a mission the mission parser accepts, with the same canonical mission
 *    JSON: e.g. the simulator's "faults" key is skipped by the mission loader); an accepted
 *    scenario validates, its canonical JSON parses back to the same text,
 *    and its plant and sensor parameters and initial state are accepted. When the core accepts
 *    its mission, a run of up to 2 s (bounded RK4 steps) completes without error (or stops
 *    on the plant's divergence, which its own parameters may cause, or refuses an injected
 *    fault its mode cannot do), every control step's
 *    command is finite and within the configured limits, and the results are finite and
 *    written as valid JSON (marv_sim_result_json). */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "fuzz_check.h"
#include "marv/marv_mission.h"
#include "marv/marv_node.h"
#include "marv_mission/json.h"
#include "marv_mission/mission.h"
#include "marv_sim/batch.h"
#include "marv_sim/scenario.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define BIG_ARENA (4u * 1024u * 1024u) /* 8 KiB of the densest JSON needs ~200 KiB */
#define RUN_SECONDS 2.0
#define RUN_MAX_RK4_STEPS 20000.0

static unsigned char *g_big; /* the documents' arena (the mission set stays in it) */
static unsigned char *g_rt;  /* the round trips' arena */

static const char ERR_PREFIX[] = "scenario error: ";

static int starts_with_prefix(const char *err)
{
    return strncmp(err, ERR_PREFIX, sizeof ERR_PREFIX - 1u) == 0;
}

static int nul_terminated(const char *s, size_t cap) { return memchr(s, '\0', cap) != NULL; }

/* ------------------------------------------------------------------ JSON */
static void check_tree(const marv_json_value *v, int depth, size_t size)
{
    size_t i, j;
    FUZZ_CHECK(v != NULL, "NULL value in the tree");
    FUZZ_CHECK(depth <= MARV_JSON_MAX_DEPTH + 1, "depth %d", depth);
    FUZZ_CHECK(v->line >= 1 && v->col >= 1 && (size_t)v->line <= size + 1u &&
                   (size_t)v->col <= size + 1u,
               "value at %d:%d in %u bytes", v->line, v->col, (unsigned)size);
    switch (v->type) {
    case MARV_JSON_NULL:
        break;
    case MARV_JSON_BOOL:
        FUZZ_CHECK(v->u.boolean == 0 || v->u.boolean == 1, "boolean %d", v->u.boolean);
        break;
    case MARV_JSON_NUMBER:
        FUZZ_CHECK(isfinite(v->u.number), "number %g", v->u.number);
        break;
    case MARV_JSON_STRING:
        FUZZ_CHECK(v->u.string.s != NULL && v->u.string.s[v->u.string.len] == '\0' &&
                       v->u.string.len <= size,
                   "string of %u bytes", (unsigned)v->u.string.len);
        break;
    case MARV_JSON_ARRAY:
        FUZZ_CHECK(v->u.array.count == 0u || v->u.array.items != NULL, "array without items");
        FUZZ_CHECK(v->u.array.count <= size, "array of %u in %u bytes",
                   (unsigned)v->u.array.count, (unsigned)size);
        for (i = 0u; i < v->u.array.count; ++i) {
            check_tree(v->u.array.items[i], depth + 1, size);
        }
        break;
    case MARV_JSON_OBJECT:
        FUZZ_CHECK(v->u.object.count == 0u || v->u.object.members != NULL,
                   "object without members");
        FUZZ_CHECK(v->u.object.count <= size, "object of %u in %u bytes",
                   (unsigned)v->u.object.count, (unsigned)size);
        for (i = 0u; i < v->u.object.count; ++i) {
            const marv_json_member *m = &v->u.object.members[i];
            FUZZ_CHECK(m->key != NULL && m->key[m->key_len] == '\0' && m->key_len <= size,
                       "key of %u bytes", (unsigned)m->key_len);
            FUZZ_CHECK(m->line >= 1 && m->col >= 1, "key at %d:%d", m->line, m->col);
            if (v->u.object.count <= 64u) {
                for (j = 0u; j < i; ++j) {
                    const marv_json_member *o = &v->u.object.members[j];
                    FUZZ_CHECK(o->key_len != m->key_len || memcmp(o->key, m->key, m->key_len) != 0,
                               "duplicate key '%s' accepted", m->key);
                }
            }
            check_tree(m->value, depth + 1, size);
        }
        break;
    default:
        FUZZ_CHECK(0, "value type %d", (int)v->type);
    }
}

static int same_tree(const marv_json_value *a, const marv_json_value *b)
{
    size_t i;
    if (a->type != b->type || a->line != b->line || a->col != b->col) {
        return 0;
    }
    switch (a->type) {
    case MARV_JSON_BOOL:
        return a->u.boolean == b->u.boolean;
    case MARV_JSON_NUMBER:
        return memcmp(&a->u.number, &b->u.number, sizeof(double)) == 0;
    case MARV_JSON_STRING:
        return a->u.string.len == b->u.string.len &&
               memcmp(a->u.string.s, b->u.string.s, a->u.string.len) == 0;
    case MARV_JSON_ARRAY:
        if (a->u.array.count != b->u.array.count) {
            return 0;
        }
        for (i = 0u; i < a->u.array.count; ++i) {
            if (!same_tree(a->u.array.items[i], b->u.array.items[i])) {
                return 0;
            }
        }
        return 1;
    case MARV_JSON_OBJECT:
        if (a->u.object.count != b->u.object.count) {
            return 0;
        }
        for (i = 0u; i < a->u.object.count; ++i) {
            const marv_json_member *x = &a->u.object.members[i], *y = &b->u.object.members[i];
            if (x->key_len != y->key_len || memcmp(x->key, y->key, x->key_len) != 0 ||
                x->line != y->line || x->col != y->col || !same_tree(x->value, y->value)) {
                return 0;
            }
        }
        return 1;
    case MARV_JSON_NULL:
    default:
        return 1;
    }
}

static void check_json_error(const marv_json_error *e, size_t size, int may_oom)
{
    FUZZ_CHECK(nul_terminated(e->message, sizeof e->message) && e->message[0] != '\0',
               "JSON error without a message");
    if (e->out_of_memory) {
        FUZZ_CHECK(may_oom, "out of memory in the big arena: %s", e->message);
        return;
    }
    FUZZ_CHECK(e->line >= 1 && e->col >= 1 && e->offset <= size,
               "JSON error at %d:%d offset %u of %u: %s", e->line, e->col, (unsigned)e->offset,
               (unsigned)size, e->message);
}

/* Returns 1 when the text is valid JSON. */
static int fuzz_json(const char *text, size_t size, const uint8_t *data)
{
    marv_arena big, small;
    marv_json_error e1, e2;
    const marv_json_value *t1, *t2;
    unsigned char *buf;
    size_t cap, mark;
    marv_arena_init(&big, g_big, BIG_ARENA);
    memset(&e1, 0, sizeof e1);
    t1 = marv_json_parse(text, size, &big, &e1);
    if (t1 == NULL) {
        check_json_error(&e1, size, 0);
        FUZZ_CHECK(big.used == 0u && big.top == 0u, "a failed parse kept %u+%u bytes",
                   (unsigned)big.used, (unsigned)big.top);
    } else {
        FUZZ_CHECK(big.top == 0u, "the top stack holds %u bytes after a parse",
                   (unsigned)big.top);
        check_tree(t1, 1, size);
    }

    /* the same text in a small arena: 0..31 bytes of arena per byte of text */
    cap = size * (size_t)(data[0] & 0x1Fu) + (size_t)(data[size - 1u]);
    buf = (unsigned char *)malloc(cap > 0u ? cap : 1u);
    FUZZ_CHECK(buf != NULL, "malloc");
    marv_arena_init(&small, cap > 0u ? buf : NULL, cap);
    mark = marv_arena_mark(&small);
    memset(&e2, 0, sizeof e2);
    t2 = marv_json_parse(text, size, &small, &e2);
    if (t2 == NULL) {
        check_json_error(&e2, size, 1);
        FUZZ_CHECK(small.used == mark && small.top == 0u, "a failed parse kept memory");
        FUZZ_CHECK(e2.out_of_memory || (t1 == NULL && e2.line == e1.line && e2.col == e1.col &&
                                        strcmp(e2.message, e1.message) == 0),
                   "small arena (%u bytes): '%s' at %d:%d, big arena: %s", (unsigned)cap,
                   e2.message, e2.line, e2.col, t1 != NULL ? "valid" : e1.message);
    } else {
        FUZZ_CHECK(t1 != NULL && same_tree(t1, t2),
                   "small arena (%u bytes) parsed what the big one %s", (unsigned)cap,
                   t1 != NULL ? "parsed differently" : "refused");
        FUZZ_CHECK(small.used <= cap && small.high_water <= cap, "arena beyond its cap");
    }
    free(buf);
    return t1 != NULL;
}

/* ------------------------------------------------------------------ mission */
static char g_json1[MARV_MISSION_JSON_MAX], g_json2[MARV_MISSION_JSON_MAX];
static char g_mission_err[512]; /* the mission parser's message of the current input */

/* The canonical JSON of m parses back to a mission with the same canonical JSON. */
static void mission_round_trip(const marv_mission *m, char *out, size_t cap)
{
    marv_arena a;
    marv_mission_set again;
    char err[512];
    int n, n2, rc;
    n = marv_mission_to_json(m, NULL, out, cap);
    FUZZ_CHECK(n > 0 && (size_t)n < cap && strlen(out) == (size_t)n,
               "canonical JSON of '%s' does not fit %u bytes (%d)", m->name, (unsigned)cap, n);
    marv_arena_init(&a, g_rt, BIG_ARENA);
    memset(&again, 0, sizeof again);
    rc = marv_mission_parse(out, (size_t)n, "canonical", &a, &again, err, sizeof err);
    FUZZ_CHECK(rc == 0 && again.count == 1u, "canonical JSON does not parse back (%d): %s\n  %s",
               rc, err, out);
    n2 = marv_mission_to_json(&again.cases[0], NULL, g_json2, sizeof g_json2);
    FUZZ_CHECK(n2 == n && strcmp(g_json2, out) == 0,
               "canonical JSON changes on a round trip:\n  %s\n  %s", out, g_json2);
}

/* A mission the core accepts: the core's mapping and a node take it. */
static void mission_into_core(const marv_mission *m)
{
    static marv_node node;
    marv_mission_params mp;
    marv_node_config nc;
    int rc;
    FUZZ_CHECK(marv_mission_to_params(m, &mp) == 0, "to_params refused a checked mission");
    FUZZ_CHECK(marv_node_default_config(&nc) == MARV_OK, "node default config");
    rc = marv_mission_controller_config(&mp, &nc.ctrl);
    FUZZ_CHECK(rc == MARV_OK, "core_check passed, controller_config refused: %d", rc);
    rc = marv_mission_start_pose(&mp, &nc.ctrl, &nc.start_tractor, nc.start_gamma);
    FUZZ_CHECK(rc == MARV_OK, "core_check passed, start_pose refused: %d", rc);
    FUZZ_CHECK(marv_node_fit_sync(&nc) == MARV_OK, "fit_sync, period %u ms", nc.ctrl.period_ms);
    rc = marv_node_init(&node, &nc, 0u);
    FUZZ_CHECK(rc == MARV_OK || (rc == MARV_NODE_E_SYNC && nc.ctrl.period_ms <= 6u),
               "a node refuses the mission '%s' (period %u ms): %d", m->name, nc.ctrl.period_ms,
               rc);
}

/* Returns the mission parser's code; fills *set (valid while g_big is not reused). */
static int fuzz_mission(const char *text, size_t size, int json_ok, marv_mission_set *set)
{
    marv_arena a;
    char err[512];
    size_t i;
    int rc;
    marv_arena_init(&a, g_big, BIG_ARENA);
    memset(set, 0xA5, sizeof *set);
    memset(err, 'x', sizeof err);
    rc = marv_mission_parse(text, size, "fuzz", &a, set, err, sizeof err);
    memcpy(g_mission_err, err, sizeof g_mission_err);
    g_mission_err[sizeof g_mission_err - 1u] = '\0';
    FUZZ_CHECK(rc == 0 || rc == MARV_MISSION_E_SYNTAX || rc == MARV_MISSION_E_INVALID,
               "mission parse returned %d", rc);
    FUZZ_CHECK((rc == MARV_MISSION_E_SYNTAX) == !json_ok, "mission parse %d, JSON %s", rc,
               json_ok ? "valid" : "invalid");
    if (rc != 0) {
        FUZZ_CHECK(nul_terminated(err, sizeof err) && starts_with_prefix(err),
                   "mission error message '%.80s'", err);
        FUZZ_CHECK(set->cases == NULL && set->count == 0u, "a failed parse returned cases");
        FUZZ_CHECK(a.used == 0u && a.top == 0u, "a failed parse kept arena memory");
        return rc;
    }
    FUZZ_CHECK(set->count >= 1u && set->cases != NULL, "no case in a parsed document");
    for (i = 0u; i < set->count; ++i) {
        const marv_mission *m = &set->cases[i];
        size_t j;
        FUZZ_CHECK(nul_terminated(m->name, sizeof m->name) && m->name[0] != '\0', "case name");
        for (j = 0u; j < i; ++j) {
            FUZZ_CHECK(strcmp(set->cases[j].name, m->name) != 0, "duplicate case name '%s'",
                       m->name);
        }
        rc = marv_mission_validate_spec(m, NULL, err, sizeof err);
        FUZZ_CHECK(rc == 0, "an accepted case fails validation: %s", err);
    }
    /* the round trips and the core (the first cases: the cost of a run stays bounded) */
    for (i = 0u; i < set->count && i < 4u; ++i) {
        const marv_mission *m = &set->cases[i];
        mission_round_trip(m, g_json1, sizeof g_json1);
        rc = marv_mission_core_check(m, "fuzz", NULL, err, sizeof err);
        FUZZ_CHECK(rc == 0 || rc == MARV_MISSION_E_INVALID, "core_check returned %d", rc);
        if (rc == 0) {
            mission_into_core(m);
        } else {
            FUZZ_CHECK(starts_with_prefix(err), "core_check message '%.80s'", err);
        }
    }
    return 0;
}

/* ------------------------------------------------------------------ scenario */
typedef struct {
    float u_max, w_max; /* the command limits of the run */
    unsigned steps;
} run_limits;

static void on_control(void *ctx, const marv_sim_step_info *s)
{
    run_limits *lim = (run_limits *)ctx;
    const marv_controller_outputs *o = s->ctrl;
    lim->steps++;
    FUZZ_CHECK(isfinite(o->u0_cmd) && isfinite(o->w0_cmd) && isfinite(o->v_left_mps) &&
                   isfinite(o->v_right_mps),
               "run: non-finite command at %g s", s->t_s);
    FUZZ_CHECK(isfinite(s->u_drive) && isfinite(s->w_drive), "run: drive %g %g at %g s",
               s->u_drive, s->w_drive, s->t_s);
    FUZZ_CHECK(fabsf(o->u0_cmd) <= lim->u_max * 1.0001f && fabsf(o->w0_cmd) <= lim->w_max * 1.0001f,
               "run: command %g m/s %g rad/s beyond %g/%g at %g s", (double)o->u0_cmd,
               (double)o->w0_cmd, (double)lim->u_max, (double)lim->w_max, s->t_s);
}

static void scenario_run(const marv_sim_scenario *sc0)
{
    static marv_sim_scenario sc;
    marv_sim_result res;
    marv_sim_observer obs;
    marv_mission_params mp;
    marv_controller_config cfg;
    run_limits lim;
    char err[512];
    double rk4_steps;
    int rc, i;
    sc = *sc0;
    if (sc.mission.duration_s > RUN_SECONDS) {
        sc.mission.duration_s = RUN_SECONDS;
    }
    rk4_steps = sc.mission.duration_s / sc.rk4_dt_s;
    if (!(rk4_steps <= RUN_MAX_RK4_STEPS)) {
        return; /* too slow for a fuzz run */
    }
    rc = marv_sim_mission_config(&sc, &mp, &cfg, err, sizeof err);
    FUZZ_CHECK(rc == MARV_OK, "the core accepted the mission, the run's config did not: %s", err);
    memset(&lim, 0, sizeof lim);
    /* curvature saturation: the limits; off: each at its plausibility limit (best scales
     * further down to the limits) */
    lim.u_max = cfg.sup.saturation == MARV_SAT_OFF ? cfg.sup.u_plausible_mps : cfg.sup.u_max_mps;
    lim.w_max = cfg.sup.saturation == MARV_SAT_OFF ? cfg.sup.w_plausible_rps : cfg.sup.w_max_rps;
    memset(&obs, 0, sizeof obs);
    obs.ctx = &lim;
    obs.on_control = on_control;
    obs.state_period_s = 1.0;
    rc = marv_sim_batch_run(&sc, &obs, &res, err, sizeof err);
    if (rc == MARV_SIM_BATCH_E_PLANT && strstr(err, "non-finite") != NULL) {
        /* the plant's own parameters (vehicle.theta: any finite values, theta1, theta2 > 0)
         * can make its ODE diverge (stiff: explicit RK4 at rk4_dt_s), which the simulator
         * detects and reports: an outcome, not a fault of the code */
        return;
    }
    if (rc == MARV_SIM_BATCH_E_CONFIG && sc.faults.n > 0 && strncmp(err, "fault '", 7u) == 0) {
        /* an injected fault this run mode cannot do (a bus fault outside live mode, an
         * encoder fault with ideal sensors, ...: docs/faults.md): refused with its reason */
        return;
    }
    FUZZ_CHECK(rc == MARV_OK, "the run of an accepted scenario failed (%d): %s", rc, err);
    FUZZ_CHECK(isfinite(res.rms_cross_track_m) && isfinite(res.final_cross_track_m) &&
                   isfinite(res.max_cross_track_m) && isfinite(res.progress_m) &&
                   isfinite(res.sim_time_s) && isfinite(res.mean_abs_u0_mps),
               "run: non-finite results (rms %g, final %g, max %g, progress %g, t %g)",
               res.rms_cross_track_m, res.final_cross_track_m, res.max_cross_track_m,
               res.progress_m, res.sim_time_s);
    for (i = 0; i < sc.mission.vehicle.n_trailers; ++i) {
        FUZZ_CHECK(isfinite(res.max_abs_gamma_deg[i]) && res.max_abs_gamma_deg[i] >= 0.0,
                   "run: max |gamma_%d| %g", i + 1, res.max_abs_gamma_deg[i]);
    }
    FUZZ_CHECK(res.sim_time_s <= sc.mission.duration_s + sc.mission.control_dt_s + 1e-6,
               "run: %g s simulated of %g", res.sim_time_s, sc.mission.duration_s);
    /* the result contract (marv_sim --json, tools/marv sweeps) is valid JSON */
    {
        static char json[4096];
        marv_arena a;
        marv_json_error e;
        const int n = marv_sim_result_json(&res, json, sizeof json);
        FUZZ_CHECK(n > 0 && (size_t)n < sizeof json, "result JSON of %d bytes", n);
        marv_arena_init(&a, g_rt, BIG_ARENA);
        memset(&e, 0, sizeof e);
        FUZZ_CHECK(marv_json_parse(json, (size_t)n, &a, &e) != NULL,
                   "the result JSON is not JSON (%d:%d %s):\n  %s", e.line, e.col, e.message, json);
    }
}

static void fuzz_scenario(const char *text, size_t size, int mission_rc,
                          const marv_mission_set *mset)
{
    marv_sim_scenario_set set;
    char err[512];
    size_t i;
    int rc;
    memset(&set, 0, sizeof set);
    rc = marv_sim_scenario_parse(text, size, "fuzz", &set, err, sizeof err);
    FUZZ_CHECK(rc == 0 || rc == MARV_SIM_SCENARIO_E_SYNTAX || rc == MARV_SIM_SCENARIO_E_INVALID,
               "scenario parse returned %d", rc);
    FUZZ_CHECK((rc == MARV_SIM_SCENARIO_E_SYNTAX) == (mission_rc == MARV_MISSION_E_SYNTAX),
               "scenario parse %d, mission parse %d", rc, mission_rc);
    if (rc != 0) {
        FUZZ_CHECK(nul_terminated(err, sizeof err) && starts_with_prefix(err),
                   "scenario error message '%.80s'", err);
        FUZZ_CHECK(set.cases == NULL && set.count == 0u, "a failed parse returned cases");
        return;
    }
    FUZZ_CHECK(mission_rc == 0 && mset->count == set.count,
               "a scenario document the mission parser refuses (%d: %s) or reads as %u cases",
               mission_rc, g_mission_err, (unsigned)mset->count);
    for (i = 0u; i < set.count; ++i) {
        const marv_sim_scenario *sc = &set.cases[i];
        marv_sim_plant_params pp;
        marv_sim_sensor_params sp;
        static marv_sim_plant pl;
        char *json;
        FUZZ_CHECK(marv_sim_scenario_validate(sc, NULL, err, sizeof err) == 0,
                   "an accepted scenario fails validation: %s", err);
        if (i < 4u) {
            /* the same mission as the mission parser's */
            FUZZ_CHECK(marv_mission_to_json(&sc->mission, NULL, g_json1, sizeof g_json1) > 0 &&
                           marv_mission_to_json(&mset->cases[i], NULL, g_json2,
                                                sizeof g_json2) > 0 &&
                           strcmp(g_json1, g_json2) == 0,
                       "case %u: the parsers read different missions:\n  %s\n  %s",
                       (unsigned)i, g_json1, g_json2);
            /* the scenario's canonical JSON round trip */
            json = marv_sim_scenario_to_json(sc);
            FUZZ_CHECK(json != NULL, "scenario to_json");
            {
                marv_sim_scenario_set again;
                char *json2;
                memset(&again, 0, sizeof again);
                rc = marv_sim_scenario_parse(json, strlen(json), "canonical", &again, err,
                                             sizeof err);
                FUZZ_CHECK(rc == 0 && again.count == 1u,
                           "canonical scenario JSON does not parse back (%d): %s\n  %s", rc, err,
                           json);
                json2 = marv_sim_scenario_to_json(&again.cases[0]);
                FUZZ_CHECK(json2 != NULL && strcmp(json, json2) == 0,
                           "canonical scenario JSON changes on a round trip:\n  %s\n  %s", json,
                           json2 != NULL ? json2 : "(null)");
                free(json2);
                marv_sim_scenario_set_free(&again);
            }
            free(json);
        }
        FUZZ_CHECK(marv_sim_scenario_plant_params(sc, &pp) == 0,
                   "accepted scenario, plant parameters refused");
        FUZZ_CHECK(marv_sim_scenario_sensor_params(sc, &sp) == 0,
                   "accepted scenario, sensor parameters refused");
        FUZZ_CHECK(marv_sim_plant_init(&pl, &pp) == 0, "plant init refused");
        FUZZ_CHECK(marv_sim_scenario_apply_initial(sc, &pl) == 0,
                   "accepted scenario, initial state refused");
        if (i == 0u && marv_mission_core_check(&sc->mission, NULL, NULL, err, sizeof err) == 0) {
            scenario_run(sc);
        }
    }
    marv_sim_scenario_set_free(&set);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *text = (const char *)data;
    marv_mission_set mset;
    int json_ok, mission_rc;
    if (size == 0u) {
        return 0;
    }
    if (g_big == NULL) {
        g_big = (unsigned char *)malloc(BIG_ARENA);
        g_rt = (unsigned char *)malloc(BIG_ARENA);
        FUZZ_CHECK(g_big != NULL && g_rt != NULL, "malloc");
    }
    json_ok = fuzz_json(text, size, data);
    mission_rc = fuzz_mission(text, size, json_ok, &mset); /* mset: in g_big from here on */
    fuzz_scenario(text, size, mission_rc, &mset);
    return 0;
}
