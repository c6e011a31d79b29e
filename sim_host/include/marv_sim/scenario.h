/**
 * @file scenario.h
 * @brief Scenario files (JSON, issue 4 format) -> array of marv_sim_scenario structs,
 *        validation with key-path messages, canonical JSON serialisation, helpers that turn a
 *        scenario into plant / sensor parameters and the initial state.
 *
 * A file holds one scenario object or {"cases": [scenario, ...]} (then "cases" is the only
 * top-level key, the array is non-empty and names are unique).
 *
 * Scenario keys (R = required; everything else optional with the default shown):
 *   name         R  string, 1..63 chars of [A-Za-z0-9_.+-]
 *   path         R  {"type":"lemniscate","a_m":>0} | {"type":"circle","r_m":>0}
 *                   | {"type":"line","x0_m":,"y0_m":,"heading_deg":} (all three required)
 *                   | {"type":"polyline","points":[[x,y],...]} (2..32 points, no two
 *                     consecutive points equal)
 *   speed_mps    R  number, |v| <= 2 (signed, negative = reversing)
 *   duration_s   R  number, 0 < d <= 1e6
 *   initial      R  {"x_m" R, "y_m" R, "heading_deg" R, "gamma1_deg".."gammaN_deg" (0)};
 *                   |gamma_i| < jackknife_deg; a gammaK_deg with K > n_trailers is rejected
 *   method          "paper"; a name from the method table (marv_sim_method_table())
 *   sensors         "ideal" | "encoders"
 *   limits          {"u_mps": 0.75, "w_dps": 100}; each > 0 or null (= no saturation)
 *   seed            1; integer 0..2^53
 *   vehicle         {"n_trailers": 2, "L0_m": 0.30, "L_m": [0.455 x N], "Lh_m": [0.28 x N-1],
 *                    "b_m": 0.20, "track_m": 0.33, "wheel_radius_m": 0.0975,
 *                    "theta": [eq. 13]}; L_m has exactly n_trailers entries, Lh_m n_trailers-1
 *                   (the offsets behind trailers 1..N-1); L > 0, Lh >= 0, b >= 0,
 *                   theta1, theta2 > 0
 *   gains           {"K1":0.8,"K2":0.8,"ku":4,"kw":4,"lambda_K1":0.015,"lambda_ku":0.2,
 *                    "lambda_kw":0.1, "gain_unit":"deg"|"rad", "gain_sign":"abs"|"positive",
 *                    "gain_update":"nominal"|"compound", "gain_input":"kinematic"|"command"}; gains > 0, lambdas >= 0; the three
 *                   gain_* default from the method table; a value pinned by the method (e.g.
 *                   gain_unit of "paper_rad") may not be contradicted
 *   sim             {"rk4_dt_s": 0.001 in (0, 0.1], "control_dt_s": 0.1 in [rk4_dt, 10],
 *                    control_dt an integer multiple of rk4_dt}
 *   saturation      "drive" (controller does not saturate; only the drive clips u and w
 *                   separately) | "curvature" (controller scales its command to the limits,
 *                   keeping the curvature w/u)
 *   jackknife_deg   90, in (0, 180]
 *   noise           {"hitch_counts_std": 0 (>= 0; > 0 needs "sensors": "encoders")}
 *   encoders        {"wheel_ticks_per_rev": 76600 (integer >= 1),
 *                    "hitch_counts_per_rev": 4096 (integer 2..16777216),
 *                    "hitch_offset_deg": [0 x N] (n_trailers entries)}
 *
 * Error messages (in the caller's buffer):
 *   "scenario error: <key path>: <problem>"            e.g.
 *   "scenario error: cases[2].path.a_m: must be > 0"
 *   "scenario error: speed_mps: must be a number (got string)"
 *   "scenario error: initial.x_m: missing required key"
 *   "scenario error: vehicle.colour: unknown key (expected one of: n_trailers, ...)"
 *   "scenario error: <line>:<col>: <JSON syntax problem>"      (syntax errors)
 * The key path of the top level is "(top level)". marv_sim_scenario_load_file() inserts
 * "<file>: " after "scenario error: ".
 */
#ifndef MARV_SIM_SCENARIO_H
#define MARV_SIM_SCENARIO_H

#include <stddef.h>
#include <stdint.h>

#include "marv_sim/plant.h"
#include "marv_sim/sensors.h"

#ifdef __cplusplus
extern "C" {
#endif

#define MARV_SIM_SCENARIO_NAME_MAX 64   /**< buffer size; names up to 63 characters */
#define MARV_SIM_POLYLINE_MIN 2
#define MARV_SIM_POLYLINE_MAX 32
#define MARV_SIM_SPEED_MAX_MPS 2.0
#define MARV_SIM_DURATION_MAX_S 1e6

/** Return codes of the scenario functions. */
#define MARV_SIM_SCENARIO_E_IO (-1101)       /**< file cannot be opened/read */
#define MARV_SIM_SCENARIO_E_SYNTAX (-1102)   /**< not valid JSON */
#define MARV_SIM_SCENARIO_E_INVALID (-1103)  /**< valid JSON, invalid scenario */
#define MARV_SIM_SCENARIO_E_NOMEM (-1104)    /**< out of memory */

typedef enum {
    MARV_SIM_PATH_LEMNISCATE = 0,
    MARV_SIM_PATH_CIRCLE,
    MARV_SIM_PATH_LINE,
    MARV_SIM_PATH_POLYLINE
} marv_sim_path_type;

typedef struct {
    marv_sim_path_type type;
    double a_m;                                   /**< lemniscate */
    double r_m;                                   /**< circle (centred at origin, CCW) */
    double x0_m, y0_m, heading_deg;               /**< line: a point and the direction */
    int n_points;                                 /**< polyline */
    double points[MARV_SIM_POLYLINE_MAX][2];
} marv_sim_path_spec;

typedef enum { MARV_SIM_GAIN_UNIT_DEG = 0, MARV_SIM_GAIN_UNIT_RAD } marv_sim_gain_unit;
typedef enum { MARV_SIM_GAIN_SIGN_ABS = 0, MARV_SIM_GAIN_SIGN_POSITIVE } marv_sim_gain_sign;
typedef enum {
    MARV_SIM_GAIN_UPDATE_NOMINAL = 0,
    MARV_SIM_GAIN_UPDATE_COMPOUND
} marv_sim_gain_update;
typedef enum { MARV_SIM_SAT_DRIVE = 0, MARV_SIM_SAT_CURVATURE } marv_sim_saturation;
/** Which omega0ref feeds eqs. 26-28: the kinematic reference (default) or the final command. */
typedef enum { MARV_SIM_GAIN_INPUT_KINEMATIC = 0, MARV_SIM_GAIN_INPUT_COMMAND } marv_sim_gain_input;

/** Gain adjustment methods. Add a row to the table in scenario.c (and an id here) to extend. */
typedef enum {
    MARV_SIM_METHOD_FIXED = 0,       /**< "fixed": no gain adjustment */
    MARV_SIM_METHOD_PAPER,           /**< "paper": eqs. 26-28, w0_ref in deg/s, nominal */
    MARV_SIM_METHOD_PAPER_RAD,       /**< "paper_rad": as paper with w0_ref in rad/s */
    MARV_SIM_METHOD_PAPER_COMPOUND,  /**< "paper_compound": eqs. 26-28 applied to the
                                          previous adjusted gain (literal K1 = K1/(1+...)) */
    MARV_SIM_METHOD_COUNT
} marv_sim_method;

#define MARV_SIM_PIN_UNIT 1u
#define MARV_SIM_PIN_SIGN 2u
#define MARV_SIM_PIN_UPDATE 4u

typedef struct {
    const char *name;                 /**< as written in files */
    marv_sim_method id;
    int adjusts_gains;                /**< 0 for "fixed" */
    marv_sim_gain_unit unit;          /**< defaults for gains.gain_* */
    marv_sim_gain_sign sign;
    marv_sim_gain_update update;
    unsigned pinned;                  /**< MARV_SIM_PIN_* the file may not contradict */
    const char *description;
} marv_sim_method_info;

/** The method table (count in *n). */
const marv_sim_method_info *marv_sim_method_table(size_t *n);
/** Row by name, NULL if unknown. */
const marv_sim_method_info *marv_sim_method_find(const char *name);
/** Row by id, NULL if out of range. */
const marv_sim_method_info *marv_sim_method_info_get(marv_sim_method id);

typedef struct {
    double K1, K2, ku, kw;
    double lambda_K1, lambda_ku, lambda_kw;
    marv_sim_gain_unit gain_unit;     /**< unit of w0_ref in eqs. 26-28 */
    marv_sim_gain_sign gain_sign;     /**< abs: |w0_ref|; positive: max(w0_ref, 0) */
    marv_sim_gain_update gain_update; /**< nominal: from the nominal gain; compound: from the
                                           previous adjusted gain */
    marv_sim_gain_input gain_input;   /**< "kinematic" (omega0ref^k, default) | "command" */
} marv_sim_gains;

typedef struct {
    int n_trailers;                          /**< 1..MARV_SIM_MAX_TRAILERS */
    double L[MARV_SIM_MAX_ELEMENTS];         /**< L[1..N] (file "L_m"), L[0] unused */
    double Lh[MARV_SIM_MAX_ELEMENTS];        /**< Lh[0] = "L0_m", Lh[1..N-1] = "Lh_m" */
    double b_m, track_m, wheel_radius_m;
    double theta[6];
} marv_sim_vehicle;

/** One scenario. Units as in the file (names carry them). */
typedef struct {
    char name[MARV_SIM_SCENARIO_NAME_MAX];
    marv_sim_path_spec path;
    double speed_mps;
    double duration_s;
    struct {
        double x_m, y_m;                         /**< control point */
        double heading_deg;                      /**< psi_N */
        double gamma_deg[MARV_SIM_MAX_ELEMENTS]; /**< gamma_deg[1..N] */
    } initial;
    marv_sim_method method;
    marv_sim_sensor_mode sensors;
    int u_limit_enabled;                         /**< 0 = null in the file */
    double u_limit_mps;
    int w_limit_enabled;
    double w_limit_dps;
    uint64_t seed;
    marv_sim_vehicle vehicle;
    marv_sim_gains gains;
    double rk4_dt_s, control_dt_s;
    marv_sim_saturation saturation;
    double jackknife_deg;
    double hitch_noise_counts_std;
    uint32_t wheel_ticks_per_rev;
    uint32_t hitch_counts_per_rev;
    double hitch_offset_deg[MARV_SIM_MAX_ELEMENTS]; /**< [1..N] */
} marv_sim_scenario;

typedef struct {
    marv_sim_scenario *cases;
    size_t count;
} marv_sim_scenario_set;

/** All optional fields at their defaults; required ones zero / empty / lemniscate a=0. */
void marv_sim_scenario_default(marv_sim_scenario *sc);

/**
 * Value checks on a filled struct (ranges, counts, cross-field rules); the parser runs it on
 * every case. prefix (NULL or "" for none) is prepended to key paths, e.g. "cases[2]".
 * Returns 0 or MARV_SIM_SCENARIO_E_INVALID with the message in err.
 */
int marv_sim_scenario_validate(const marv_sim_scenario *sc, const char *prefix, char *err,
                               size_t errlen);

/**
 * Parse len bytes of JSON text. source (may be NULL) is inserted into messages. On success
 * out->cases is malloc'ed (free with marv_sim_scenario_set_free()); on failure out is empty.
 */
int marv_sim_scenario_parse(const char *text, size_t len, const char *source,
                            marv_sim_scenario_set *out, char *err, size_t errlen);

/** Read and parse a file (MARV_SIM_SCENARIO_E_IO: "scenario error: FILE: cannot open: ..."). */
int marv_sim_scenario_load_file(const char *filename, marv_sim_scenario_set *out, char *err,
                                size_t errlen);

void marv_sim_scenario_set_free(marv_sim_scenario_set *set);

/**
 * Canonical JSON of one scenario: one line, every key present (defaults explicit), fixed key
 * order, shortest round-trip numbers. Parsing it gives back an identical struct. Returns a
 * malloc'ed string (free()) or NULL when out of memory.
 */
char *marv_sim_scenario_to_json(const marv_sim_scenario *sc);

/** One-line summary, e.g. "paper_a (lemniscate a=2.00 m, speed -0.35 m/s, 90.0 s, method
 *  paper)". Returns snprintf's value. */
int marv_sim_scenario_describe(const marv_sim_scenario *sc, char *buf, size_t n);

/** Plant parameters of the scenario (vehicle, limits, rk4_dt, jackknife), then validated. */
int marv_sim_scenario_plant_params(const marv_sim_scenario *sc, marv_sim_plant_params *p);
/** Sensor parameters of the scenario (mode, resolutions, offsets, noise, seed). */
int marv_sim_scenario_sensor_params(const marv_sim_scenario *sc, marv_sim_sensor_params *p);
/** Place an initialised plant at the scenario's initial configuration. */
int marv_sim_scenario_apply_initial(const marv_sim_scenario *sc, marv_sim_plant *pl);

const char *marv_sim_path_type_name(marv_sim_path_type t);
const char *marv_sim_sensor_mode_name(marv_sim_sensor_mode m);
const char *marv_sim_saturation_name(marv_sim_saturation s);

#ifdef __cplusplus
}
#endif

#endif /* MARV_SIM_SCENARIO_H */
