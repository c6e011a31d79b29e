/**
 * @file marv_gains.h
 * @brief Online gain adjustment against jackknife, eqs. (26)-(28) of
 *        Bertolani & Sarcinelli-Filho (2021).
 *
 *     K1 = K1 / (1 + lambda_K1 w0ref)     eq. (26)   (K2 is never adjusted)
 *     ku = ku / (1 + lambda_ku w0ref)     eq. (27)
 *     kw = kw / (1 + lambda_kw w0ref)     eq. (28)
 * applied while |w0ref| > 20 deg/s, or |psi0_dot| > 20 deg/s, or |psi1_dot| > 20 deg/s, or
 * |psi2_dot| > 10 deg/s (paper, sec. 3.3). Generalised to N trailers: one psi_dot threshold per
 * element 0..N, the last element's 10 deg/s, the others 20 deg/s. All thresholds are params.
 *
 * The paper leaves three points open; every reading is selectable:
 *  (a) unit of w0ref inside the formula: MARV_GAINS_UNIT_DEG (default) or MARV_GAINS_UNIT_RAD;
 *  (b) sign: MARV_GAINS_SIGN_ABS uses |w0ref| (default), MARV_GAINS_SIGN_POSITIVE uses
 *      max(0, w0ref). The divisor is clamped to >= 1 in every mode, so it can never be zero
 *      or negative (and gains never increase above nominal);
 *  (c) update: MARV_GAINS_UPDATE_NOMINAL (default) divides the nominal gain each step, so the
 *      gains return to nominal as soon as the condition stops holding;
 *      MARV_GAINS_UPDATE_COMPOUND divides the previous step's gain while the condition holds
 *      and resets to nominal when it stops.
 * In every mode a gain never falls below gain_floor * nominal (default 1 %), so it can never
 * reach 0 (COMPOUND decays geometrically; NOMINAL meets the floor only for absurd rates, e.g.
 * ku at |w0ref| > 495 deg/s).
 * MARV_GAINS_FIXED disables the adjustment (always nominal); MARV_GAINS_PAPER applies it.
 *
 * Evidence for the defaults: Fig. 5 of the paper shows K1 dropping visibly in the curves and
 * returning to exactly 0.8 on smooth stretches (=> nominal update, not a permanent compound
 * decay). With rad/s, lambda_K1 = 0.015 at 30 deg/s (0.52 rad/s) gives K1 = 0.794, a drop
 * below 1 % that would be invisible in Fig. 5; with deg/s it gives 0.552. Either turning
 * direction is a jackknife risk, hence |w0ref|.
 *
 * Inputs are rad/s whatever the unit mode. w0ref is the tractor's angular-rate reference; the
 * K1 it produces is needed to compute w0ref itself, so the controller passes the latest
 * available one (the previous step's).
 */
#ifndef MARV_GAINS_H
#define MARV_GAINS_H

#include "marv_types.h"

#if MARV_MAX_TRAILERS < 1 || MARV_MAX_TRAILERS > 9
#error "marv_gains: MARV_MAX_TRAILERS must be in 1..9 (error-code layout)"
#endif

/** Adjustment method. */
typedef enum marv_gains_method {
    MARV_GAINS_FIXED = 0, /**< no adjustment, always the nominal gains */
    MARV_GAINS_PAPER = 1  /**< eqs. (26)-(28) under the paper's condition */
} marv_gains_method;

/** Unit of w0ref inside eqs. (26)-(28). */
typedef enum marv_gains_unit_mode {
    MARV_GAINS_UNIT_DEG = 0, /**< deg/s (default) */
    MARV_GAINS_UNIT_RAD = 1  /**< rad/s */
} marv_gains_unit_mode;

/** Sign handling of w0ref inside eqs. (26)-(28). */
typedef enum marv_gains_sign_mode {
    MARV_GAINS_SIGN_ABS = 0,     /**< |w0ref| (default) */
    MARV_GAINS_SIGN_POSITIVE = 1 /**< max(0, w0ref) */
} marv_gains_sign_mode;

/** What eqs. (26)-(28) divide. */
typedef enum marv_gains_update_mode {
    MARV_GAINS_UPDATE_NOMINAL = 0, /**< the nominal gain, each step (default) */
    MARV_GAINS_UPDATE_COMPOUND = 1 /**< the previous step's gain, floored; reset when inactive */
} marv_gains_update_mode;

/** @name Error codes of marv_gains (range -350..-399)
 *  @{ */
#define MARV_GAINS_E_K1 (-351)        /**< K1 nominal non-finite or <= 0 */
#define MARV_GAINS_E_K2 (-352)        /**< K2 nominal non-finite or <= 0 */
#define MARV_GAINS_E_KU (-353)        /**< ku nominal non-finite or <= 0 */
#define MARV_GAINS_E_KW (-354)        /**< kw nominal non-finite or <= 0 */
#define MARV_GAINS_E_LAMBDA_K1 (-355) /**< lambda_K1 non-finite or < 0 */
#define MARV_GAINS_E_LAMBDA_KU (-356) /**< lambda_ku non-finite or < 0 */
#define MARV_GAINS_E_LAMBDA_KW (-357) /**< lambda_kw non-finite or < 0 */
#define MARV_GAINS_E_W0REF_THR (-358) /**< w0ref_threshold non-finite or < 0 */
#define MARV_GAINS_E_N (-359)         /**< n_trailers outside 1..MARV_MAX_TRAILERS */
#define MARV_GAINS_E_PSIDOT_THR(i) (-360 - (i)) /**< psi_dot_threshold[i] (i=0..N) non-finite or < 0: -360..-369 */
#define MARV_GAINS_E_METHOD (-371)    /**< method not a marv_gains_method */
#define MARV_GAINS_E_UNIT (-372)      /**< unit not a marv_gains_unit_mode */
#define MARV_GAINS_E_SIGN (-373)      /**< sign not a marv_gains_sign_mode */
#define MARV_GAINS_E_UPDATE (-374)    /**< update not a marv_gains_update_mode */
#define MARV_GAINS_E_FLOOR (-375)     /**< gain_floor non-finite or outside (0, 1] */
#define MARV_GAINS_E_NOT_INIT (-376)  /**< marv_gains_update() before a successful init */
/** @} */

/** Parameters of the adjustment. Rates in rad/s. */
typedef struct marv_gains_params {
    marv_gains_method method;
    marv_gains_unit_mode unit;
    marv_gains_sign_mode sign;
    marv_gains_update_mode update;
    marv_real K1;        /**< nominal K1 (paper 0.8) */
    marv_real K2;        /**< K2 (paper 0.8), never adjusted */
    marv_real ku;        /**< nominal ku (paper 4) */
    marv_real kw;        /**< nominal kw (paper 4) */
    marv_real lambda_K1; /**< paper 0.015 */
    marv_real lambda_ku; /**< paper 0.2 */
    marv_real lambda_kw; /**< paper 0.1 */
    marv_real w0ref_threshold; /**< rad/s (paper 20 deg/s) */
    int n_trailers;      /**< N: psi_dot_threshold[0..N] are used */
    marv_real psi_dot_threshold[MARV_MAX_TRAILERS + 1]; /**< rad/s; default 20 deg/s, [N] 10 deg/s */
    marv_real gain_floor; /**< gains never below this fraction of nominal, (0, 1] (0.01) */
} marv_gains_params;

/** One set of gains. */
typedef struct marv_gain_set {
    marv_real K1;
    marv_real K2;
    marv_real ku;
    marv_real kw;
} marv_gain_set;

/** Adjustment state; caller-owned, set up by marv_gains_init(). */
typedef struct marv_gains {
    marv_gains_params p;
    marv_gain_set g; /**< current gains */
    int active;      /**< 1 when the condition held at the last update */
    int ready;       /**< 1 after a successful marv_gains_init() */
} marv_gains;

/**
 * Paper values for @p n_trailers trailers: method PAPER, deg/s, abs, nominal update,
 * K1 = K2 = 0.8, ku = kw = 4, lambdas 0.015 / 0.2 / 0.1, w0ref threshold 20 deg/s,
 * psi_dot thresholds 20 deg/s for elements 0..N-1 and 10 deg/s for element N, floor 0.01.
 * @return MARV_OK, MARV_E_NULL, or MARV_GAINS_E_N (then the fields are filled for N = 2).
 */
int marv_gains_default_params(marv_gains_params *p, int n_trailers);

/**
 * @return MARV_OK, MARV_E_NULL or the first failing code in the order method, unit, sign,
 *         update, K1, K2, ku, kw, lambdas, w0ref threshold, n_trailers, psi_dot thresholds,
 *         floor.
 */
int marv_gains_validate(const marv_gains_params *p);

/**
 * Validate and copy @p p; current gains = nominal, inactive.
 * @return MARV_OK, MARV_E_NULL or a validation code (then @p g is marked not ready).
 */
int marv_gains_init(marv_gains *g, const marv_gains_params *p);

/** Current gains back to nominal, inactive. NULL is ignored. */
void marv_gains_reset(marv_gains *g);

/**
 * One control step: evaluate the condition and update the gains.
 * @param w0ref    tractor angular-rate reference, rad/s
 * @param psi_dot  angular rates of elements 0..N (rad/s), psi_dot[0] the tractor
 * @param out      optional (may be NULL): copy of the gains after the update
 * @return MARV_OK, MARV_E_NULL, MARV_GAINS_E_NOT_INIT, or MARV_E_NONFINITE (then the gains
 *         are left unchanged and copied to @p out: the previous gains are the conservative
 *         choice; the supervisor is expected to stop on the error).
 */
int marv_gains_update(marv_gains *g, marv_real w0ref, const marv_real psi_dot[],
                      marv_gain_set *out);

/**
 * The divisor 1 + lambda f(w0ref) of eqs. (26)-(28) for @p p's unit and sign modes, clamped
 * to >= 1. Returns 1 for a NULL @p p or a non-finite argument.
 */
marv_real marv_gains_divisor(const marv_gains_params *p, marv_real lambda, marv_real w0ref);

#endif /* MARV_GAINS_H */
