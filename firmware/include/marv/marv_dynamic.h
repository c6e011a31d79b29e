/**
 * @file marv_dynamic.h
 * @brief Dynamic compensator (inner loop) of the tractor, eqs. (21)-(25) of
 *        Bertolani & Sarcinelli-Filho (2021), built on the dynamic model of eq. (12) with the
 *        identified parameters of eq. (13).
 *
 * Model, eq. (12) (the paper's eq. 14 shows theta_3/theta_0, a typo for theta_3/theta_1):
 *     u0_dot = (theta3/theta1) w0^2 - (theta4/theta1) u0 + u0_ref/theta1
 *     w0_dot = -(theta5/theta2) u0 w0 - (theta6/theta2) w0 + w0_ref/theta2
 * Law, eqs. (21)-(25):
 *     delta1 = d/dt u0_ref^k + ku (u0_ref^k - u0)              eqs. (22), (24)
 *     delta2 = d/dt w0_ref^k + kw (w0_ref^k - w0)              eqs. (23), (25)
 *     u0_ref = theta1 delta1 - theta3 w0^2 + theta4 u0         eq. (21)
 *     w0_ref = theta2 delta2 + theta5 u0 w0 + theta6 w0        eq. (21)
 * Substituting the law into the model gives u0_dot = delta1, w0_dot = delta2 exactly, so with
 * a constant kinematic reference the velocity errors decay as exp(-ku t), exp(-kw t).
 *
 * Derivative of the kinematic reference (state kept in marv_dyn): backward finite difference
 * over the control period, d/dt r_k = (r_k - r_{k-1}) / dt. The first step after
 * marv_dyn_init()/marv_dyn_reset() uses derivative 0. Optionally (deriv_tau > 0) the raw
 * difference goes through a first-order low-pass with time constant deriv_tau (s),
 *     d_k = d_{k-1} + dt/(deriv_tau + dt) (raw_k - d_{k-1}),  d before the first step = 0;
 * deriv_tau = 0 (default) disables the filter (d_k = raw_k).
 *
 * ku, kw are passed to every step because the gain adjustment (marv_gains.h) changes them;
 * the params hold the nominal values.
 */
#ifndef MARV_DYNAMIC_H
#define MARV_DYNAMIC_H

#include "marv_types.h"

/** @name Error codes of marv_dynamic (range -320..-349)
 *  @{ */
#define MARV_DYN_E_THETA1 (-321)   /**< theta1 non-finite or <= 0 */
#define MARV_DYN_E_THETA2 (-322)   /**< theta2 non-finite or <= 0 */
#define MARV_DYN_E_THETA3 (-323)   /**< theta3 non-finite */
#define MARV_DYN_E_THETA4 (-324)   /**< theta4 non-finite */
#define MARV_DYN_E_THETA5 (-325)   /**< theta5 non-finite */
#define MARV_DYN_E_THETA6 (-326)   /**< theta6 non-finite */
#define MARV_DYN_E_KU (-327)       /**< ku (params or step argument) non-finite or <= 0 */
#define MARV_DYN_E_KW (-328)       /**< kw (params or step argument) non-finite or <= 0 */
#define MARV_DYN_E_DT (-329)       /**< dt non-finite or <= 0 */
#define MARV_DYN_E_TAU (-330)      /**< deriv_tau non-finite or < 0 */
#define MARV_DYN_E_NOT_INIT (-331) /**< marv_dyn_step() on a state not set up by marv_dyn_init() */
/** @} */

/** Parameters of the compensator. */
typedef struct marv_dyn_params {
    marv_real theta1; /**< eq. (13): 0.23882 */
    marv_real theta2; /**< 0.23938 */
    marv_real theta3; /**< 0.0038418 */
    marv_real theta4; /**< 0.9435 */
    marv_real theta5; /**< -0.007849 */
    marv_real theta6; /**< 0.92249 */
    marv_real ku;     /**< nominal gain of eq. (22), 1/s (paper: 4) */
    marv_real kw;     /**< nominal gain of eq. (23), 1/s (paper: 4) */
    marv_real dt;     /**< control period, s (paper: 0.1) */
    marv_real deriv_tau; /**< low-pass time constant of the reference derivative, s; 0 = off */
} marv_dyn_params;

/** Compensator state; caller-owned, set up by marv_dyn_init(). */
typedef struct marv_dyn {
    marv_dyn_params p;
    marv_real u_ref_prev; /**< previous kinematic reference u0_ref^k */
    marv_real w_ref_prev; /**< previous kinematic reference w0_ref^k */
    marv_real du_f;       /**< (filtered) derivative of u0_ref^k */
    marv_real dw_f;       /**< (filtered) derivative of w0_ref^k */
    int primed;           /**< 0 until the first step after init/reset */
    int ready;            /**< 1 after a successful marv_dyn_init() */
} marv_dyn;

/** Output of one step (the commands plus the terms, for logging). */
typedef struct marv_dyn_output {
    marv_real u0_ref; /**< eq. (21), command to the tractor, m/s */
    marv_real w0_ref; /**< eq. (21), rad/s */
    marv_real du_ref; /**< derivative of u0_ref^k used, m/s^2 */
    marv_real dw_ref; /**< derivative of w0_ref^k used, rad/s^2 */
    marv_real delta1; /**< eq. (22) */
    marv_real delta2; /**< eq. (23) */
} marv_dyn_output;

/**
 * theta of eq. (13), ku = kw = 4, dt = 0.1 s, deriv_tau = 0 (filter off).
 * @return MARV_OK, or MARV_E_NULL.
 */
int marv_dyn_default_params(marv_dyn_params *p);

/**
 * @return MARV_OK, MARV_E_NULL or the first failing code in the order theta1..theta6, ku,
 *         kw, dt, deriv_tau.
 */
int marv_dyn_validate(const marv_dyn_params *p);

/**
 * Validate and copy @p p into @p d and reset the derivative state.
 * @return MARV_OK, MARV_E_NULL or a validation code (then @p d is marked not ready).
 */
int marv_dyn_init(marv_dyn *d, const marv_dyn_params *p);

/** Forget the previous reference: the next step uses derivative 0. NULL is ignored. */
void marv_dyn_reset(marv_dyn *d);

/**
 * Stateless law, eqs. (21)-(25), with the reference derivatives given.
 * @return MARV_OK, MARV_E_NULL, a validation code of @p p, MARV_DYN_E_KU/KW for the gains
 *         passed, or MARV_E_NONFINITE; on error every output field is 0.
 */
int marv_dyn_law(const marv_dyn_params *p, marv_real du_ref, marv_real dw_ref,
                 marv_real u_ref_k, marv_real w_ref_k, marv_real u0, marv_real w0, marv_real ku,
                 marv_real kw, marv_dyn_output *out);

/**
 * One control period: form the reference derivatives (see the file comment), then apply
 * marv_dyn_law().
 * @param u_ref_k, w_ref_k  kinematic references of the tractor (marv_kin_to_tractor())
 * @param u0, w0            measured tractor velocities
 * @param ku, kw            current (possibly adjusted) gains, > 0
 * @return as marv_dyn_law(), or MARV_DYN_E_NOT_INIT. On error the outputs are 0 and the
 *         derivative state is left unchanged.
 */
int marv_dyn_step(marv_dyn *d, marv_real u_ref_k, marv_real w_ref_k, marv_real u0,
                  marv_real w0, marv_real ku, marv_real kw, marv_dyn_output *out);

#endif /* MARV_DYNAMIC_H */
