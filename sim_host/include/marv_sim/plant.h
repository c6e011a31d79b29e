/**
 * @file plant.h
 * @brief Host plant simulator: Pioneer 3-DX tractor (paper eq. 12 dynamics, unicycle kinematics)
 *        pushing/pulling N passive off-axle trailers, integrated with classic RK4 in double.
 *
 * This is an independent double-precision implementation; it does not use the firmware's chain
 * code (it is the test oracle for it).
 *
 * Conventions (same as docs/DEV_NOTES.md):
 *  - Element 0 = tractor, 1..N = trailers, N = last. Arrays indexed by element have
 *    MARV_SIM_MAX_ELEMENTS entries and are indexed 0..N; per-hitch arrays (gamma, L) use
 *    indices 1..N and leave index 0 unused.
 *  - gamma_i = psi_{i-1} - psi_i (positive counter-clockwise).
 *  - L[i]  (i = 1..N)   : hitch-to-axle length of trailer i (paper L1, L2).
 *  - Lh[i] (i = 0..N-1) : off-axle offset of the hitch behind element i's axle midpoint
 *                         (Lh[0] = paper L0, Lh[1] = paper L1_0). Lh[N] is unused.
 *  - psi_i is the direction from trailer i's axle towards its hitch (the element's "forward").
 *  - Control point: x_c = x_N - b cos psi_N, y_c = y_N - b sin psi_N.
 *  - SI units: metres, radians, seconds. Headings are NOT wrapped (continuous), so that a
 *    trajectory can be compared without 2*pi jumps.
 *
 * Model (state x0, y0, psi0, u0, w0, gamma_1..N, left/right wheel travel):
 *   u0' = th3/th1 w0^2 - th4/th1 u0 + u_ref/th1
 *   w0' = -th5/th2 u0 w0 - th6/th2 w0 + w_ref/th2
 *   x0' = u0 cos psi0, y0' = u0 sin psi0, psi0' = w0
 *   for i = 1..N: w_i = (u_{i-1} sin g_i - w_{i-1} Lh[i-1] cos g_i) / L[i]
 *                 u_i = u_{i-1} cos g_i + w_{i-1} Lh[i-1] sin g_i
 *                 g_i' = w_{i-1} - w_i
 *   sL' = u0 - w0 track/2, sR' = u0 + w0 track/2   (wheel contact-point travel)
 * The drive command (u_ref, w_ref) is saturated by the drive limits, then held constant for the
 * whole of marv_sim_plant_step().
 */
#ifndef MARV_SIM_PLANT_H
#define MARV_SIM_PLANT_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/** Maximum number of passive trailers. */
#define MARV_SIM_MAX_TRAILERS 4
/** Tractor + trailers. */
#define MARV_SIM_MAX_ELEMENTS (MARV_SIM_MAX_TRAILERS + 1)

#define MARV_SIM_PI 3.14159265358979323846
#define MARV_SIM_DEG2RAD (MARV_SIM_PI / 180.0)
#define MARV_SIM_RAD2DEG (180.0 / MARV_SIM_PI)

/** Error codes of the simulator library (plant -1000..-1049, sensors -1050..-1099). */
#define MARV_SIM_OK 0
#define MARV_SIM_E_NULL (-1000)          /**< NULL pointer argument */
#define MARV_SIM_E_N_TRAILERS (-1001)    /**< n_trailers outside 1..MARV_SIM_MAX_TRAILERS */
#define MARV_SIM_E_THETA (-1002)         /**< theta non-finite, or theta1 <= 0, or theta2 <= 0 */
#define MARV_SIM_E_L (-1003)             /**< some L[i] (i = 1..N) non-finite or <= 0 */
#define MARV_SIM_E_LH (-1004)            /**< some Lh[i] (i = 0..N-1) non-finite or < 0 */
#define MARV_SIM_E_B (-1005)             /**< b non-finite or < 0 */
#define MARV_SIM_E_TRACK (-1006)         /**< track non-finite or <= 0 */
#define MARV_SIM_E_WHEEL_RADIUS (-1007)  /**< wheel radius non-finite or <= 0 */
#define MARV_SIM_E_U_LIMIT (-1008)       /**< u limit enabled and non-finite or <= 0 */
#define MARV_SIM_E_W_LIMIT (-1009)       /**< w limit enabled and non-finite or <= 0 */
#define MARV_SIM_E_RK4_DT (-1010)        /**< rk4_dt non-finite or outside (0, 0.1] s */
#define MARV_SIM_E_JACKKNIFE (-1011)     /**< jackknife threshold non-finite or outside (0, pi] */
#define MARV_SIM_E_NONFINITE (-1012)     /**< a state / command input is NaN or infinite */
#define MARV_SIM_E_DT (-1013)            /**< step dt non-finite, <= 0 or > 1e6 substeps */
#define MARV_SIM_E_DIVERGED (-1014)      /**< the integrated state became non-finite */
#define MARV_SIM_E_NOT_INIT (-1015)      /**< plant used before a successful init */

/** Human-readable text for any MARV_SIM_E_* code (sensor codes included); never NULL. */
const char *marv_sim_strerror(int code);

/** Plant parameters. Fill with marv_sim_plant_params_default() and override. */
typedef struct {
    int n_trailers;                       /**< N, 1..MARV_SIM_MAX_TRAILERS */
    double theta[6];                      /**< true plant theta_1..theta_6 (theta[0] = theta_1) */
    double L[MARV_SIM_MAX_ELEMENTS];      /**< L[1..N] hitch-to-axle, m (L[0] unused) */
    double Lh[MARV_SIM_MAX_ELEMENTS];     /**< Lh[0..N-1] off-axle offsets, m (Lh[N] unused) */
    double b;                             /**< control point behind the last axle, m */
    double track;                         /**< tractor wheel track (left-right distance), m */
    double wheel_radius;                  /**< tractor wheel radius, m */
    int u_limit_enabled;                  /**< 1: |u_ref| clipped to u_limit; 0: no saturation */
    double u_limit;                       /**< m/s, > 0 */
    int w_limit_enabled;                  /**< 1: |w_ref| clipped to w_limit; 0: no saturation */
    double w_limit;                       /**< rad/s, > 0 */
    double rk4_dt;                        /**< maximum RK4 step, s, (0, 0.1] */
    double jackknife_threshold;           /**< |gamma_i| >= this is jackknife, rad, (0, pi] */
} marv_sim_plant_params;

/**
 * Paper defaults: N = 2, theta of eq. 13, L = {-, 0.455, 0.455}, Lh = {0.30, 0.28}, b = 0.20,
 * track 0.33, wheel radius 0.0975, limits 0.75 m/s and 100 deg/s on, rk4_dt 1 ms, jackknife
 * 90 deg. For N != 2 use marv_sim_plant_params_default_n() (replicates L = 0.455, Lh = 0.28).
 */
void marv_sim_plant_params_default(marv_sim_plant_params *p);
/** As marv_sim_plant_params_default() with n trailers (n clamped to 1..MAX). */
void marv_sim_plant_params_default_n(marv_sim_plant_params *p, int n);
/** 0 if valid, else the first failing MARV_SIM_E_* code (checked in the order of the list). */
int marv_sim_plant_params_validate(const marv_sim_plant_params *p);

/** Integrated state. */
typedef struct {
    double x0, y0, psi0;                  /**< tractor axle midpoint and heading */
    double u0, w0;                        /**< actual tractor velocities, m/s and rad/s */
    double gamma[MARV_SIM_MAX_ELEMENTS];  /**< gamma[1..N], rad (gamma[0] unused, kept 0) */
    double wheel_travel[2];               /**< [0] left, [1] right wheel travel, m (signed) */
} marv_sim_plant_state;

/** The plant. Treat fields as read-only; use the functions. */
typedef struct {
    marv_sim_plant_params p;
    marv_sim_plant_state s;
    double t;                             /**< simulated time, s */
    double u_cmd, w_cmd;                  /**< last applied (saturated) drive command */
    int jackknifed;                       /**< latched: 1 once any |gamma_i| >= threshold */
    double jackknife_time;                /**< time of the first jackknife (valid if latched) */
    int jackknife_hitch;                  /**< hitch index 1..N of the first jackknife */
    int initialised;
} marv_sim_plant;

/** Outputs derived from the state. */
typedef struct {
    int n_trailers;
    double t;
    double x[MARV_SIM_MAX_ELEMENTS], y[MARV_SIM_MAX_ELEMENTS]; /**< axle midpoints 0..N */
    double psi[MARV_SIM_MAX_ELEMENTS];                         /**< headings 0..N, unwrapped */
    double u[MARV_SIM_MAX_ELEMENTS], w[MARV_SIM_MAX_ELEMENTS]; /**< element velocities 0..N */
    double gamma[MARV_SIM_MAX_ELEMENTS];                       /**< gamma[1..N] */
    double psi_dot[MARV_SIM_MAX_ELEMENTS];                     /**< = w[i], for convenience */
    double hitch_x[MARV_SIM_MAX_ELEMENTS];                     /**< hitch i (1..N): between */
    double hitch_y[MARV_SIM_MAX_ELEMENTS];                     /**<   element i-1 and i */
    double xc, yc;                                             /**< control point */
    double wheel_left, wheel_right;                            /**< wheel surface speeds, m/s */
    int jackknife_now;                                         /**< instantaneous check */
} marv_sim_plant_output;

/** Validate p, copy it, zero state (chain aligned at the origin heading 0), t = 0. */
int marv_sim_plant_init(marv_sim_plant *pl, const marv_sim_plant_params *p);

/**
 * Place the chain from the control point: (xc, yc) control point, psi_n heading of the last
 * trailer, gamma[1..N] hitch angles (gamma[0] ignored; NULL = all zero). Velocities, wheel
 * travel and time are reset to 0 and the jackknife latch is re-evaluated at t = 0.
 */
int marv_sim_plant_set_from_control_point(marv_sim_plant *pl, double xc, double yc,
                                          double psi_n, const double *gamma);

/** Set the full state directly (time reset to t, jackknife latch re-evaluated). */
int marv_sim_plant_set_state(marv_sim_plant *pl, const marv_sim_plant_state *s, double t);

/**
 * Advance by dt seconds with the command (u_ref m/s, w_ref rad/s) held constant. The command
 * is saturated by the drive limits first. dt is split into n = ceil(dt / rk4_dt) equal RK4
 * sub-steps; the jackknife latch is checked after every sub-step.
 */
int marv_sim_plant_step(marv_sim_plant *pl, double u_ref, double w_ref, double dt);

/** Drive saturation of one command pair as applied by marv_sim_plant_step(). */
void marv_sim_plant_saturate(const marv_sim_plant_params *p, double u_ref, double w_ref,
                             double *u_out, double *w_out);

/** Fill out from the current state. */
void marv_sim_plant_get_output(const marv_sim_plant *pl, marv_sim_plant_output *out);

/** 1 if any |gamma_i| >= threshold in the current state (no latching), else 0. */
int marv_sim_plant_jackknife_now(const marv_sim_plant *pl);

/** Time derivative of the state (exposed for tests): dx = f(s, u_ref, w_ref) (unsaturated). */
void marv_sim_plant_derivative(const marv_sim_plant_params *p, const marv_sim_plant_state *s,
                               double u_ref, double w_ref, marv_sim_plant_state *ds);

#ifdef __cplusplus
}
#endif

#endif /* MARV_SIM_PLANT_H */
