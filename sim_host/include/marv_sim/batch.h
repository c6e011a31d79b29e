/**
 * @file batch.h
 * @brief Batch mode: the plant and the real controller core stepped in lockstep, no bus, no
 *        sleeping. The fast path for the paper reproduction and sweeps.
 *
 * One run: the plant starts from the scenario's initial chain (placed in double precision);
 * the controller (marv_core, the same code as on the robot) is configured from the scenario's
 * mission alone (marv_mission_controller_config()), initialised with the mission's start pose
 * as it computes it itself (marv_mission_start_pose()), started, and stepped at
 * the control period (10 Hz) with the sensor model's measurements; its command is held
 * constant over the plant's RK4 steps until the next control step. The run ends at
 * `duration_s` or at the first jackknife (|gamma_i| >= jackknife_deg at any RK4 step).
 *
 * Metrics (the result contract of `tools/marv sim`, see docs/simulator.md):
 *  - jackknife, jackknife_time_s, max_abs_gamma_deg per hitch (over every RK4 step);
 *  - cross-track error: distance from the TRUE control point to the closest path point
 *    (sampled at every control step, by a path tracker separate from the controller's);
 *    rms over the second half of the run (t >= sim_time_s / 2), and its final value;
 *  - progress_m: signed arc length travelled by the closest point;
 *  - sim_time_s: simulated time reached;
 *  - completed: no jackknife, not stopped by the supervisor (final mode not FAULT), and
 *    progress_m * sign(speed_mps) >= MARV_SIM_COMPLETED_FRACTION * |speed_mps| * duration_s
 *    (duration_s: the mission's, or the live run's --duration)
 *    (progress in the direction the speed's sign gives along the path; see
 *    marv_sim_result_completed()).
 */
#ifndef MARV_SIM_BATCH_H
#define MARV_SIM_BATCH_H

#include <stddef.h>
#include <stdint.h>

#include "marv/marv_controller.h"
#include "marv/marv_mission.h"
#include "marv_sim/plant.h"
#include "marv_sim/scenario.h"
#include "marv_sim/sensors.h"

#ifdef __cplusplus
extern "C" {
#endif

#define MARV_SIM_BATCH_E_CONFIG (-1201) /**< the scenario does not map to a valid controller */
#define MARV_SIM_BATCH_E_PLANT (-1202)  /**< plant or sensor initialisation/step failed */

/** The share of |speed_mps| * duration_s a run must travel along the path to be completed. */
#define MARV_SIM_COMPLETED_FRACTION 0.7

/** Result of one run (all the contract fields plus diagnostics). */
typedef struct {
    char name[MARV_SIM_SCENARIO_NAME_MAX];
    const char *method;                       /**< method name as in scenario files */
    int n_trailers;
    int jackknife;
    double jackknife_time_s;                  /**< valid when jackknife */
    double max_abs_gamma_deg[MARV_SIM_MAX_ELEMENTS]; /**< [0..N-1] = hitch 1..N */
    double rms_cross_track_m;
    double final_cross_track_m;
    double max_cross_track_m;
    double progress_m;
    double sim_time_s;
    /* diagnostics */
    int final_mode;                           /**< marv_mode at the end */
    uint32_t faults;                          /**< supervisor fault bits latched at the end */
    double fault_time_s;                      /**< first time the controller was in FAULT, or -1 */
    uint32_t control_steps;
    uint32_t saturated_steps;                 /**< steps where the controller saturated */
    uint32_t gain_active_steps;               /**< steps where the gain adjustment acted */
    double min_K1, min_ku, min_kw;            /**< smallest gains used */
    double mean_abs_u0_mps;                   /**< mean |u0| (a measure of the speed kept) */
    uint32_t forward_steps;                   /**< method best: steps in the forward recovery */
    uint32_t recoveries;                      /**< method best: forward recoveries started */
    double mean_speed_scale;                  /**< method best: mean v / |speed| reversing */
    int completed;                            /**< marv_sim_result_completed() of the run */
} marv_sim_result;

/** Accumulates the result metrics of a run (batch and live mode share it). */
typedef struct {
    marv_sim_result *res;
    marv_path path;
    marv_path_tracker trk;        /**< tracks the TRUE control point, apart from the controller */
    double duration_s, t0;
    double speed_mps;             /**< the mission's signed speed (after any override) */
    double sum_sq;                /**< squared cross-track errors of the second half */
    long n_sq;
    double sum_abs_u_dt;
} marv_sim_metrics;

/** Starts the metrics of a run whose plant is at its initial state. */
int marv_sim_metrics_init(marv_sim_metrics *m, const marv_sim_scenario *sc, const marv_path *path,
                          const marv_path_tracker_config *tcfg, const marv_sim_plant *pl,
                          marv_sim_result *res);
/** At every control instant: cross-track error and progress of the true control point. */
void marv_sim_metrics_path(marv_sim_metrics *m, const marv_sim_plant *pl, int final);
/** After every plant step of length dt: max |gamma|, mean |u0|. */
void marv_sim_metrics_plant(marv_sim_metrics *m, const marv_sim_plant *pl, double dt);
/** The controller's state after a control step (mode, faults, gains). */
void marv_sim_metrics_controller(marv_sim_metrics *m, double t, int mode, uint32_t faults,
                                 int saturated, int gains_active, double K1, double ku, double kw);
/**
 * The completion rule of a run: 1 when there was no jackknife, the final mode is not
 * MARV_MODE_FAULT (not stopped by the supervisor) and the signed progress along the path, in
 * the direction of the sign of `speed_mps`, is at least MARV_SIM_COMPLETED_FRACTION of
 * |speed_mps| * duration_s; else 0 (also for a zero or non-finite speed or duration).
 */
int marv_sim_result_completed(int jackknife, int final_mode, double progress_m, double speed_mps,
                              double duration_s);
/** Ends the run: jackknife, times, rms, completed. */
void marv_sim_metrics_finish(marv_sim_metrics *m, const marv_sim_plant *pl);

/** One control step as seen by an observer (for logging). */
typedef struct {
    double t_s;
    const marv_controller_outputs *ctrl;
    double u_drive, w_drive;                  /**< what the drive applied after its own limits */
} marv_sim_step_info;

/** Optional observer of a run (e.g. the LCM log writer). Any callback may be NULL. */
typedef struct {
    void *ctx;
    /** Called once before the first step. */
    void (*on_start)(void *ctx, const marv_sim_scenario *sc);
    /** Plant state at every `state_period_s` (and at t = 0 and the last instant). */
    void (*on_state)(void *ctx, const marv_sim_plant_output *o);
    /** After every control step. */
    void (*on_control)(void *ctx, const marv_sim_step_info *s);
    double state_period_s;                    /**< default 0.02 s (50 Hz) when <= 0 */
} marv_sim_observer;

/**
 * The controller's configuration from the scenario's MISSION only (what the robot gets):
 * marv_mission_to_params() into *mp, then the core's marv_mission_controller_config().
 * Returns MARV_OK or MARV_SIM_BATCH_E_CONFIG with "<section>: rejected by the controller
 * (code N)" in `err`.
 */
int marv_sim_mission_config(const marv_sim_scenario *sc, marv_mission_params *mp,
                            marv_controller_config *cfg, char *err, size_t errlen);

/** Runs one scenario. `obs` may be NULL. Returns MARV_OK or a negative code (message in err). */
int marv_sim_batch_run(const marv_sim_scenario *sc, const marv_sim_observer *obs,
                       marv_sim_result *res, char *err, size_t errlen);

/** The one-line summary printed by `marv_sim batch` and `tools/marv run`. */
int marv_sim_result_summary(const marv_sim_result *r, char *buf, size_t n);

/** The result as one JSON object (the contract fields first). Returns snprintf's value. */
int marv_sim_result_json(const marv_sim_result *r, char *buf, size_t n);

#ifdef __cplusplus
}
#endif

#endif /* MARV_SIM_BATCH_H */
