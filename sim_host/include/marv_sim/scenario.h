/**
 * @file scenario.h
 * @brief Scenario files (JSON, issue 4 format) -> array of marv_sim_scenario structs,
 *        validation with key-path messages, canonical JSON serialisation, helpers that turn a
 *        scenario into plant / sensor parameters and the initial state.
 *
 * A scenario is a mission (firmware/mission, marv_mission/mission.h: what the robot needs)
 * plus what only the simulator needs. The mission parser reads the mission keys (and skips
 * the simulator's); this parser reads only the simulator-only keys. A file holds one scenario
 * object or {"cases": [scenario, ...]} (then "cases" is the only top-level key, the array is
 * non-empty and names are unique).
 *
 * Mission keys: see marv_mission/mission.h (name, path, speed_mps, drive, duration_s,
 * initial, method, limits incl. limits.jackknife_deg, vehicle incl. vehicle.model_theta,
 * gains, sim.control_dt_s, saturation, encoders incl. encoders.hitch_sign).
 * Simulator-only keys (optional, default shown):
 *   sensors         "ideal" | "encoders"
 *   seed            1; integer 0..2^53
 *   jackknife_deg   90, in (0, 180]: the PLANT's jackknife threshold (the run stops there);
 *                   also the default of the supervisor's limits.jackknife_deg
 *   noise           {"hitch_counts_std": 0 (>= 0; > 0 needs "sensors": "encoders")}
 *   sim.rk4_dt_s    0.001, in (0, 0.1]; sim.control_dt_s in [rk4_dt, 10] and an integer
 *                   multiple of rk4_dt
 *   vehicle.theta   [6]: the true plant's eq. (12) parameters; default: vehicle.model_theta
 *                   (the compensator's model, eq. 13 by default); theta1, theta2 > 0
 * The plant takes its geometry, drive limits, encoder resolutions, hitch offsets and signs
 * from the mission (one physical fact each); initial gammas must also be within the plant's
 * jackknife_deg.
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

#include "marv_mission/mission.h"
#include "marv_sim/faults.h"
#include "marv_sim/plant.h"
#include "marv_sim/sensors.h"

#ifdef __cplusplus
extern "C" {
#endif

#define MARV_SIM_SCENARIO_NAME_MAX MARV_MISSION_NAME_MAX /**< names up to 63 characters */
#define MARV_SIM_POLYLINE_MIN MARV_MISSION_POLYLINE_MIN
#define MARV_SIM_POLYLINE_MAX MARV_MISSION_POLYLINE_MAX
#define MARV_SIM_SPEED_MAX_MPS MARV_MISSION_SPEED_MAX_MPS
#define MARV_SIM_DURATION_MAX_S MARV_MISSION_DURATION_MAX_S

/** Return codes of the scenario functions (the mission loader's, marv_mission/io.h). */
#define MARV_SIM_SCENARIO_E_IO MARV_MISSION_E_IO           /**< -1101: cannot open/read */
#define MARV_SIM_SCENARIO_E_SYNTAX MARV_MISSION_E_SYNTAX   /**< -1102: not valid JSON */
#define MARV_SIM_SCENARIO_E_INVALID MARV_MISSION_E_INVALID /**< -1103: invalid scenario */
#define MARV_SIM_SCENARIO_E_NOMEM MARV_MISSION_E_NOMEM     /**< -1104: out of memory */

/** One scenario: a mission plus the simulator's own keys. Units as in the file. */
typedef struct {
    marv_mission mission;             /**< what the robot needs (marv_mission/mission.h) */
    marv_sim_sensor_mode sensors;
    uint64_t seed;
    double plant_theta[6];            /**< "vehicle.theta": the true plant */
    double rk4_dt_s;
    double jackknife_deg;             /**< the plant's jackknife threshold */
    double hitch_noise_counts_std;
    marv_sim_fault_set faults;        /**< injected faults (marv_sim --fault, docs/faults.md) */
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
 * order, shortest round-trip numbers, except the keys added with the mission split at what
 * their absence means ("drive" when from the speed's sign, limits.jackknife_deg when equal to
 * jackknife_deg, encoders.hitch_sign when all +1, vehicle.model_theta when eq. 13), so that
 * older files keep their canonical text. Parsing it gives back an identical struct. Returns a
 * malloc'ed string (free()) or NULL when out of memory.
 */
char *marv_sim_scenario_to_json(const marv_sim_scenario *sc);

/** One-line summary, e.g. "paper_a (lemniscate a=2.00 m, speed -0.35 m/s, 90.0 s, method
 *  paper)". Returns snprintf's value. */
int marv_sim_scenario_describe(const marv_sim_scenario *sc, char *buf, size_t n);

/** Plant parameters of the scenario (the mission's vehicle and drive limits, the plant's theta,
 *  rk4_dt and jackknife threshold), then validated. */
int marv_sim_scenario_plant_params(const marv_sim_scenario *sc, marv_sim_plant_params *p);
/** Sensor parameters of the scenario (mode; the mission's resolutions, hitch offsets and
 *  signs; noise, seed). */
int marv_sim_scenario_sensor_params(const marv_sim_scenario *sc, marv_sim_sensor_params *p);
/** Place an initialised plant at the scenario's initial configuration (the point b behind the
 *  last axle, marv_sim_plant_set_from_control_point(), in double precision). */
int marv_sim_scenario_apply_initial(const marv_sim_scenario *sc, marv_sim_plant *pl);

const char *marv_sim_sensor_mode_name(marv_sim_sensor_mode m);

#ifdef __cplusplus
}
#endif

#endif /* MARV_SIM_SCENARIO_H */
