/**
 * @file mission.h
 * @brief The robot-side mission loader (host code, C99, stdio, no heap: the caller's arena):
 *        mission files (JSON) -> marv_mission (file units, double) -> the core's
 *        marv_mission_params.
 *
 * A mission is what the robot needs to follow a path (docs/mission.md); a scenario
 * (sim_host, docs/simulator.md) is a mission plus what only the simulator needs. Both are one
 * format: a file holds one case object or {"cases": [case, ...]}. This module parses, checks
 * and writes the MISSION keys; it accepts the simulator-only keys of a scenario and skips
 * them (the scenario parser parses those), and still rejects unknown keys, naming them.
 *
 * Mission keys (R = required; everything else optional with the default shown):
 *   name         R  string, 1..63 chars of [A-Za-z0-9_.+-]
 *   path         R  {"type":"lemniscate","a_m":>0} | {"type":"circle","r_m":>0}
 *                   | {"type":"line","x0_m":,"y0_m":,"heading_deg":} (all three required)
 *                   | {"type":"polyline","points":[[x,y],...]} (2..32 points, no two
 *                     consecutive points equal)
 *   speed_mps    R  number, |v| <= 2: the signed speed of the control point along the path,
 *                   + towards increasing path parameter (the desired point velocity is
 *                   speed_mps * T)
 *   drive           "reverse" | "forward"; absent: from the sign of speed_mps (< 0 reverses,
 *                   > 0 drives forward), as before the key existed
 *   duration_s   R  number, 0 < d <= 1e6
 *   initial      R  {"x_m" R, "y_m" R, "heading_deg" R, "gamma1_deg".."gammaN_deg" (0)}:
 *                   the point b BEHIND the last trailer's axle (whatever the drive), psi_N,
 *                   gamma_i = psi_{i-1} - psi_i; |gamma_i| < limits.jackknife_deg; a
 *                   gammaK_deg with K > n_trailers is rejected
 *   method          "paper"; a name from the method table (marv_mission_method_table())
 *   limits          {"u_mps": 0.75, "w_dps": 100, "jackknife_deg": J}; u/w each > 0 or null
 *                   (= no saturation); jackknife_deg (the supervisor's guard) in (0, 180],
 *                   default: the top-level (plant) jackknife_deg when the file gives it,
 *                   else 90 (before the key existed one key set both)
 *   vehicle         {"n_trailers": 2, "L0_m": 0.30, "L_m": [0.455 x N], "Lh_m": [0.28 x N-1],
 *                    "b_m": 0.20, "track_m": 0.33, "wheel_radius_m": 0.0975,
 *                    "model_theta": [eq. 13]}; L_m has exactly n_trailers entries, Lh_m
 *                   n_trailers-1; L > 0, Lh >= 0, b >= 0; model_theta: the dynamic model the
 *                   compensator uses (eqs. 12-13), theta1, theta2 > 0
 *   gains           {"K1":0.8,"K2":0.8,"ku":4,"kw":4,"lambda_K1":0.015,"lambda_ku":0.2,
 *                    "lambda_kw":0.1, "gain_unit":"deg"|"rad", "gain_sign":"abs"|"positive",
 *                    "gain_update":"nominal"|"compound", "gain_input":"kinematic"|"command"};
 *                   gains > 0, lambdas >= 0; gain_unit/sign/update default from the method
 *                   table; a value pinned by the method may not be contradicted
 *   sim             {"control_dt_s": 0.1}: the control period, in (0, 10] s, a whole number
 *                   of milliseconds (it sits in "sim" for history)
 *   saturation      "drive" (the controller does not saturate; the drive clips u and w
 *                   separately) | "curvature" (the controller scales its command to the
 *                   limits, keeping the curvature w/u)
 *   encoders        {"wheel_ticks_per_rev": 76600 (integer >= 1),
 *                    "hitch_counts_per_rev": 4096 (integer 2..16777216),
 *                    "hitch_offset_deg": [0 x N] (the encoder's mounting offset = the
 *                      controller's calibrated zero),
 *                    "hitch_sign": [1 x N] (+1 or -1, the counting direction)}
 * Simulator-only keys (their names are known here and their values skipped; the scenario
 * parser reads them): "sensors", "seed", "jackknife_deg" (the plant's threshold; read here
 * only as the default of limits.jackknife_deg), "noise" (an object whose key names are
 * checked here: "hitch_counts_std"), "sim.rk4_dt_s", "vehicle.theta" (the true plant).
 * A new mission key is added in mission.c; a new simulator-only key in the scenario parser and
 * its name in mission.c's key tables.
 *
 * Messages: "scenario error: [<file>: ]<key path>: <problem>" (see io.h).
 */
#ifndef MARV_MISSION_MISSION_H
#define MARV_MISSION_MISSION_H

#include <stddef.h>
#include <stdint.h>

#include "marv/marv_controller.h"
#include "marv/marv_gains.h"
#include "marv/marv_mission.h"
#include "marv/marv_path.h"
#include "marv/marv_supervisor.h"
#include "marv_mission/arena.h"
#include "marv_mission/io.h"

#ifdef __cplusplus
extern "C" {
#endif

#define MARV_MISSION_NAME_MAX 64   /**< buffer size; names up to 63 characters */
#define MARV_MISSION_MAX_TRAILERS MARV_MAX_TRAILERS
#define MARV_MISSION_MAX_ELEMENTS (MARV_MAX_TRAILERS + 1)
#define MARV_MISSION_POLYLINE_MIN 2
#define MARV_MISSION_POLYLINE_MAX MARV_MISSION_MAX_POINTS
#define MARV_MISSION_SPEED_MAX_MPS 2.0
#define MARV_MISSION_DURATION_MAX_S 1e6
#define MARV_MISSION_JACKKNIFE_DEFAULT_DEG 90.0

/** Gain adjustment methods. Add a row to the table in mission.c (and an id here) to extend. */
typedef enum {
    MARV_MISSION_METHOD_FIXED = 0,      /**< "fixed": no gain adjustment */
    MARV_MISSION_METHOD_PAPER,          /**< "paper": eqs. 26-28, w0_ref in deg/s, nominal */
    MARV_MISSION_METHOD_PAPER_RAD,      /**< "paper_rad": as paper with w0_ref in rad/s */
    MARV_MISSION_METHOD_PAPER_COMPOUND, /**< "paper_compound": eqs. 26-28 applied to the
                                             previous adjusted gain (literal K1 = K1/(1+...)) */
    MARV_MISSION_METHOD_BEST,           /**< "best": our method (marv_best.h), the
                                             recommended one */
    /* the ablation of best: best with one part switched off (docs/best.md), not for use */
    MARV_MISSION_METHOD_BEST_NO_SCHEDULE,   /**< "best_no_schedule" */
    MARV_MISSION_METHOD_BEST_NO_SPEED,      /**< "best_no_speed" */
    MARV_MISSION_METHOD_BEST_NO_PREDICT,    /**< "best_no_predict" */
    MARV_MISSION_METHOD_BEST_NO_SHARE,      /**< "best_no_share" */
    MARV_MISSION_METHOD_BEST_NO_RECOVERY,   /**< "best_no_recovery" */
    MARV_MISSION_METHOD_BEST_NO_CAP,        /**< "best_no_cap" */
    MARV_MISSION_METHOD_BEST_NO_RATE,       /**< "best_no_rate" */
    MARV_MISSION_METHOD_BEST_NO_BLEND,      /**< "best_no_blend" */
    MARV_MISSION_METHOD_BEST_NO_GAIN_SCALE, /**< "best_no_gain_scale" */
    MARV_MISSION_METHOD_BEST_NO_DRIVE,      /**< "best_no_drive" */
    MARV_MISSION_METHOD_BEST_NO_POINT_DIR,  /**< "best_no_point_dir" */
    MARV_MISSION_METHOD_COUNT
} marv_mission_method;

#define MARV_MISSION_PIN_UNIT 1u
#define MARV_MISSION_PIN_SIGN 2u
#define MARV_MISSION_PIN_UPDATE 4u

typedef struct {
    const char *name;                 /**< as written in files */
    marv_mission_method id;
    int adjusts_gains;                /**< 0 for "fixed" and "best" (eqs. 26-28 not used) */
    marv_law law;                     /**< the outer-loop law: PAPER, or BEST for "best" */
    marv_gains_unit_mode unit;        /**< defaults for gains.gain_* */
    marv_gains_sign_mode sign;
    marv_gains_update_mode update;
    unsigned pinned;                  /**< MARV_MISSION_PIN_* the file may not contradict */
    uint32_t best_disabled;           /**< law BEST: MARV_BEST_OFF_* (the ablation rows) */
    const char *description;
} marv_mission_method_info;

/** The method table (count in *n). */
const marv_mission_method_info *marv_mission_method_table(size_t *n);
/** Row by name, NULL if unknown. */
const marv_mission_method_info *marv_mission_method_find(const char *name);
/** Row by id, NULL if out of range. */
const marv_mission_method_info *marv_mission_method_info_get(marv_mission_method id);

typedef struct {
    double K1, K2, ku, kw;
    double lambda_K1, lambda_ku, lambda_kw;
    marv_gains_unit_mode gain_unit;     /**< unit of w0_ref in eqs. 26-28 */
    marv_gains_sign_mode gain_sign;     /**< abs: |w0_ref|; positive: max(w0_ref, 0) */
    marv_gains_update_mode gain_update; /**< nominal / compound */
    marv_gain_input gain_input;         /**< kinematic (omega0ref^k, default) / command */
} marv_mission_gains_spec;

typedef struct {
    int n_trailers;                          /**< 1..MARV_MISSION_MAX_TRAILERS */
    double L[MARV_MISSION_MAX_ELEMENTS];     /**< L[1..N] (file "L_m"), L[0] unused */
    double Lh[MARV_MISSION_MAX_ELEMENTS];    /**< Lh[0] = "L0_m", Lh[1..N-1] = "Lh_m" */
    double b_m, track_m, wheel_radius_m;
    double model_theta[6];                   /**< the compensator's model (eq. 13 default) */
} marv_mission_vehicle;

typedef struct {
    marv_path_type type;                     /**< LEMNISCATE, CIRCLE, LINE, POLYLINE */
    double a_m;                              /**< lemniscate */
    double r_m;                              /**< circle (centred at origin, CCW) */
    double x0_m, y0_m, heading_deg;          /**< line: a point and the direction */
    int n_points;                            /**< polyline */
    double points[MARV_MISSION_POLYLINE_MAX][2];
} marv_mission_path_spec;

/** One mission, in the file's units (names carry them). */
typedef struct {
    char name[MARV_MISSION_NAME_MAX];
    marv_mission_path_spec path;
    double speed_mps;
    marv_drive drive;                        /**< AUTO when the file has no "drive" */
    double duration_s;
    struct {
        double x_m, y_m;                     /**< the point b behind the last axle */
        double heading_deg;                  /**< psi_N */
        double gamma_deg[MARV_MISSION_MAX_ELEMENTS]; /**< gamma_deg[1..N] */
    } initial;
    marv_mission_method method;
    struct {
        int u_enabled;                       /**< 0 = null in the file */
        double u_mps;
        int w_enabled;
        double w_dps;
        double jackknife_deg;                /**< the supervisor's guard (default resolved) */
    } limits;
    marv_mission_vehicle vehicle;
    marv_mission_gains_spec gains;
    double control_dt_s;                     /**< file "sim.control_dt_s" */
    marv_saturation_mode saturation;         /**< MARV_SAT_OFF = file "drive" */
    struct {
        uint32_t wheel_ticks_per_rev;
        uint32_t hitch_counts_per_rev;
        double hitch_offset_deg[MARV_MISSION_MAX_ELEMENTS]; /**< [1..N] */
        int hitch_sign[MARV_MISSION_MAX_ELEMENTS];          /**< [1..N], +1 / -1 */
    } encoders;
} marv_mission;

typedef struct {
    marv_mission *cases;
    size_t count;
} marv_mission_set;

/** The paper's vehicle (N trailers, n clamped to 1..MAX): L 0.455, L0 0.30, Lh 0.28, b 0.20,
 *  track 0.33, wheel radius 0.0975, model_theta eq. (13). */
void marv_mission_vehicle_default(marv_mission_vehicle *v, int n);
/** All optional fields at their defaults; required ones zero / empty / lemniscate a = 0. */
void marv_mission_default(marv_mission *m);
/** Sets the method and the gain_unit/sign/update it implies (explicit file values are
 *  replaced). Returns 0, or -1 when name is not in the table (m unchanged). */
int marv_mission_apply_method(marv_mission *m, const char *name);

/**
 * Parses one case object into m (defaults first): the mission keys, with the simulator-only
 * keys skipped; no value checks. Returns 0 or -1 with the error reported in r.
 */
int marv_mission_parse_case(marv_mission_reader *r, const marv_json_value *v, marv_mission *m);
/** Value checks (ranges, counts, cross-field rules), key paths under r's path; 0 or -1. */
int marv_mission_check(marv_mission_reader *r, const marv_mission *m);
/** marv_mission_check() with a fresh context: 0 or MARV_MISSION_E_INVALID (message in err). */
int marv_mission_validate_spec(const marv_mission *m, const char *prefix, char *err,
                               size_t errlen);

/** Parses len bytes of a mission or scenario document (every case, checked) into arena (the
 *  JSON tree, then out->cases: valid while the arena keeps its blocks; see
 *  marv_mission_parse_document()). On failure out is empty and the arena as before. */
int marv_mission_parse(const char *text, size_t len, const char *source, marv_arena *arena,
                       marv_mission_set *out, char *err, size_t errlen);

/**
 * The memory the robot's programs (marv_controller, marv_mission_gen) give
 * marv_mission_load_file(): a buffer of static storage duration of this many bytes, defined in
 * their main(). It holds, during the load, the file, its JSON tree and every case of the file
 * (sizeof(marv_mission), 1,088 bytes on x86-64, each). High-water marks
 * (`marv_mission_gen FILE --out F.c --memory`) of the biggest files the project ships or
 * generates:
 *   the files in scenarios/ (312..578 bytes)                        2,816..4,512 bytes
 *   tools/marv cases --set any --n 1000 --seed 1 (324,580 bytes)     2,948,688 bytes
 *     the same with --trailers 4 --sensors encoders --hitch-noise 1
 *     (447,580 bytes, the largest per case)                          3,639,696 bytes
 * (the sweeps run 1000 cases per file, tools/marv results; the ablation 500). 8 MiB is 2.3
 * times the largest. A bigger file fails cleanly, exit 2: "scenario error: FILE: file too
 * large (> 8388607 bytes)" or "scenario error: FILE: too large: needs more than 8388608 bytes
 * of parser memory". The buffer is .bss: it costs no RAM until touched, except in a program
 * that locks its memory (marv_controller --rt-priority: mlockall), where all of it becomes
 * resident.
 */
#define MARV_MISSION_ARENA_BYTES (8u * 1024u * 1024u)

/**
 * The robot's loader: reads a mission or scenario file and gives one case: the one named
 * case_name, or the first when case_name is NULL. The file, its tree and its cases are held in
 * arena only during the call (it is given back before returning, its high-water mark shows
 * what the file needed).
 * @return 0; MARV_MISSION_E_IO / _SYNTAX / _INVALID (message in err); MARV_MISSION_E_NOMEM
 *         (the arena is too small: "scenario error: FILE: file too large (> N bytes)" or
 *         "scenario error: FILE: too large: needs more than N bytes of parser memory");
 *         MARV_MISSION_E_NO_CASE ("scenario error: FILE: no case 'NAME' (cases: a, b)").
 */
int marv_mission_load_file(const char *filename, const char *case_name, marv_arena *arena,
                           marv_mission *out, char *err, size_t errlen);

/**
 * Converts to the core's params (double -> marv_real, degrees -> radians, control_dt_s ->
 * period_ms); *p is zeroed first, so unused entries are 0. The mission should have passed
 * marv_mission_check(). Returns 0, or -1 (NULL argument).
 */
int marv_mission_to_params(const marv_mission *m, marv_mission_params *p);

/**
 * The core's own checks of a checked mission: marv_mission_to_params(), then
 * marv_mission_controller_config() and marv_mission_start_pose(). A rejection is reported as
 * "scenario error: [<source>: ][<prefix>.]<section>: rejected by the controller (code N)"
 * with the section of the failing module (vehicle, path, vehicle.model_theta, gains, limits,
 * encoders, initial, ...). source and prefix may be NULL. Returns 0 or
 * MARV_MISSION_E_INVALID.
 */
int marv_mission_core_check(const marv_mission *m, const char *source, const char *prefix,
                            char *err, size_t errlen);

/** The file section a core error code points at ("vehicle" for chain codes, "path",
 *  "vehicle.model_theta", "gains", "encoders", "limits", "initial", ...; "(mission)" else). */
const char *marv_mission_section_of_code(int code);

/** Writer hooks: where the scenario's own keys go in the canonical order. */
typedef enum {
    MARV_MISSION_AT_SENSORS = 0,    /**< after "method" */
    MARV_MISSION_AT_SEED,           /**< after "limits" */
    MARV_MISSION_AT_VEHICLE_END,    /**< inside "vehicle", after wheel_radius_m */
    MARV_MISSION_AT_SIM_START,      /**< inside "sim", before control_dt_s (ends with ",") */
    MARV_MISSION_AT_JACKKNIFE       /**< after "saturation" */
} marv_mission_json_at;

typedef struct {
    /** Called at each position (may be NULL); writes its keys, each starting with ',' except
     *  at MARV_MISSION_AT_SIM_START, where each key ends with ','. */
    void (*hook)(const void *ctx, marv_mission_writer *w, marv_mission_json_at at);
    const void *ctx;
    /** What an absent limits.jackknife_deg means in the document written (the scenario's
     *  top-level jackknife_deg, or 90): the key is written only when it differs. NaN: always
     *  written. */
    double implied_jackknife_deg;
} marv_mission_json_options;

/** A buffer this big always holds marv_mission_to_json()'s text, with the scenario's hooks
 *  (the longest possible mission text is 3,732 bytes: every number 24 characters, 32
 *  polyline points, 4 trailers, a name of 63 escaped control characters; the scenario's keys
 *  add under 400; unit.mission_loader checks it). */
#define MARV_MISSION_JSON_MAX 8192u

/**
 * Canonical JSON of one mission into buf (cap bytes, NUL-terminated): one line, fixed key
 * order, shortest round-trip numbers, every key present except the optional keys at what
 * their absence means: "drive" when AUTO, limits.jackknife_deg when it equals
 * opts->implied_jackknife_deg, encoders.hitch_sign when all +1 and vehicle.model_theta when
 * eq. (13). Parsing it gives back an identical struct. opts may be NULL (no hooks,
 * limits.jackknife_deg always written). Returns the text's length, or -1 when m is NULL or the
 * text does not fit (MARV_MISSION_JSON_MAX always does).
 */
int marv_mission_to_json(const marv_mission *m, const marv_mission_json_options *opts,
                         char *buf, size_t cap);

/** One-line summary, e.g. "paper_a (lemniscate a=2.00 m, speed -0.35 m/s, 90.0 s, method
 *  paper)"; a drive given in the file is added after the speed. Returns snprintf's value. */
int marv_mission_describe(const marv_mission *m, char *buf, size_t n);

const char *marv_mission_path_type_name(marv_path_type t);
const char *marv_mission_saturation_name(marv_saturation_mode s);
const char *marv_mission_drive_name(marv_drive d);
/** Eq. (13) of the paper, theta1..theta6. */
extern const double marv_mission_theta_eq13[6];

#ifdef __cplusplus
}
#endif

#endif /* MARV_MISSION_MISSION_H */
