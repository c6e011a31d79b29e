/**
 * @file marv_best.h
 * @brief The method `best`: backs the chain along the path from any start without jackknife,
 *        up to the drive's top speed. Our method, beyond the paper (docs/best.md).
 *
 * Per control step it gives the tractor's kinematic references (u0_ref^k, w0_ref^k), which
 * the controller then hands to the dynamic compensator and the saturation as for the paper's
 * law. Two modes:
 *
 * REVERSE (the mission): a path-following law for the last trailer, moving backwards, instead
 * of the paper's point law. With theta the direction the reversing chain moves (psi_N + pi),
 * theta_p the path's direction of travel at the closest point, e the control point's offset
 * to the left of it, kappa_p the path's curvature along the travel, and f = clamp(v_ref / v,
 * 0.3, 1) (the law's bandwidth in time stays that of v_ref at higher speeds):
 *     theta_d = theta_p - sat(atan(k_y e), approach_max max(f, 0.5))   (approach the path)
 *     e_th    = wrap(theta_d - theta - asin(b kappa_p))  (the point b ahead of the axle moves
 *               asin(b / R) off the axle's heading on a curve of radius R)
 *     kappa   = kappa_a + klim(m) f k_theta e_th,  kappa_a = kappa_p / sqrt(1 - (b kappa_p)^2)
 *     u_N = -v,  w_N = v kappa                                   (the last trailer)
 * handed to the tractor by the velocity transmission (eqs. 8-11). |kappa| is capped where a
 * steady reversing turn puts the largest hitch gamma_ss_margin from the limit
 * (marv_best_curvature_for), and changes at most kappa_rate per metre travelled. Within
 * blend_e/blend_h of the path the paper's point law (eqs. 19-20, exact for the point) is
 * blended in. With the last trailer's motion prescribed, the hitch angles ahead of it obey
 * stable dynamics when reversing (d gamma_i / dt ~ (u_i / Lh_{i-1}) gamma_i, u_i < 0), so a
 * bounded curvature gives bounded hitch angles: the paper's point law asks for w_N ~ 1/b times
 * the point's error, far beyond any curvature the chain can hold.
 *
 * The margin to jackknife: m = limit - max_i max(|gamma_i|, |gamma_i(t + horizon)|), the
 * hitch angles predicted over `horizon_s` with the chain model (the backward transmission,
 * Euler in 4 steps) under the commanded (u_N, w_N); and when an element ahead of the last
 * trailer reverses at less than min_reversing_share of its speed (its hitch is no longer
 * stable), m shrinks to margin_full times that share / min_reversing_share. The schedule:
 *  - curvature: the correction on top of the path's curvature is cut by
 *    klim = clamp(m / margin_full, kappa_min_frac, 1);
 *  - speed: v = |speed| * clamp((m - margin_stop) / (margin_full - margin_stop),
 *    min_speed_frac, 1), lower still when the tractor's references would exceed the drive's
 *    limits less a headroom for the dynamic compensator (w: 95 % of w_max; u: 80 % of u_max,
 *    or up to 95 % when the requested speed itself needs it), as all velocities scale with v
 *    at a given curvature (so the drive rarely has to clip: clipping changes the curvature, a
 *    compensator out of room lags), and rising at most 0.05 a step;
 *  - when m < margin_stop: the recovery.
 *
 * FORWARD (the recovery, as a driver does it): when the margin is gone, or the chain faces
 * away from the path (|wrap(theta_d - theta)| > fwd_heading_on), the tractor drives forward,
 * the stable direction for trailers, steered directly (not by the kinematic law with
 * alpha = 0: forward, the trailers follow the tractor whatever it does, so only the tractor
 * needs steering, and a direct law is one line with a known bounded curvature):
 *     u0 = v_f,  w0 = clamp(k_fw wrap(h - psi_0), +-kappa_fwd v_f),  h = theta_d + pi,
 * i.e. the tractor turns to the heading the chain must have to reverse along the path (h from
 * the approach direction theta_d of this step), and the chain straightens behind it. It
 * resumes reversing once the reverse law can take over: the heading error within
 * fwd_done_heading, the margin at least margin_full and every hitch within fwd_done_gamma of
 * straight (after at least fwd_min_s), or after fwd_max_s.
 *
 * Deterministic and bounded: no loop depends on the data (N trailers, 4 prediction steps);
 * no heap; all state in marv_best. Error codes -880..-899.
 */
#ifndef MARV_BEST_H
#define MARV_BEST_H

#include <stdint.h>

#include "marv_chain.h"
#include "marv_types.h"

#define MARV_BEST_E_PARAM (-881) /**< a parameter non-finite, or outside its range */

/** @name Parts of the method, for the ablation (marv_best_params.disabled; 0: the method)
 *  @{ */
#define MARV_BEST_OFF_SCHEDULE 0x001u   /**< the margin does not cut the curvature correction */
#define MARV_BEST_OFF_SPEED 0x002u      /**< the margin does not slow the chain down */
#define MARV_BEST_OFF_PREDICT 0x004u    /**< the margin from the hitch angles now only */
#define MARV_BEST_OFF_SHARE 0x008u      /**< no reversing-share term in the margin */
#define MARV_BEST_OFF_RECOVERY 0x010u   /**< never forward: reverse whatever the margin */
#define MARV_BEST_OFF_CAP 0x020u        /**< kappa_max only, no steady-turn curvature cap */
#define MARV_BEST_OFF_RATE 0x040u       /**< no curvature rate limit */
#define MARV_BEST_OFF_BLEND 0x080u      /**< no point law near the path */
#define MARV_BEST_OFF_GAIN_SCALE 0x100u /**< gains not scaled with v_ref / v */
#define MARV_BEST_OFF_DRIVE 0x200u      /**< no slowing for the drive's limits (the final
                                             saturation clips, keeping the curvature) */
#define MARV_BEST_OFF_POINT_DIR 0x400u  /**< heading error of the axle, not of the point's
                                             motion on a curve (and the path's curvature
                                             for the axle's) */
#define MARV_BEST_OFF_ALL 0x7FFu
/** @} */

typedef struct {
    marv_real kappa_max;       /**< curvature limit of the reversing last trailer, 1/m (2.0;
                                    the steady-turn cap below is lower) */
    marv_real kappa_min_frac;  /**< the schedule's floor of kappa_lim / kappa_max (0.3) */
    marv_real k_y;             /**< approach gain, 1/m (4) */
    marv_real approach_max;    /**< largest approach angle, rad (60 deg) */
    marv_real k_theta;         /**< heading gain, 1/(m rad) (5) */
    marv_real horizon_s;       /**< prediction horizon of the margin, s (0.8) */
    marv_real margin_full;     /**< margin above which speed and curvature are not cut, rad
                                    (20 deg) */
    marv_real margin_stop;     /**< margin below which the recovery starts, rad (6 deg) */
    marv_real min_speed_frac;  /**< the speed schedule's floor (0.3) */
    marv_real fwd_speed;       /**< forward speed of the recovery, m/s (0.4; capped by the
                                    drive's limit) */
    marv_real fwd_heading_on;  /**< heading error that starts the recovery, rad (135 deg) */
    marv_real fwd_done_heading;/**< ... and that ends it, rad (45 deg) */
    marv_real fwd_done_gamma;  /**< every hitch within this of straight to end it, rad (35 deg) */
    marv_real fwd_k;           /**< tractor heading gain forward, 1/s (1.5) */
    marv_real kappa_fwd;       /**< tractor curvature limit forward, 1/m (1.25) */
    marv_real fwd_min_s;       /**< shortest recovery, s (1.0) */
    marv_real fwd_max_s;       /**< longest recovery, s (20) */
    marv_real v_ref;           /**< above this speed the heading gain and the approach angle
                                    shrink with v_ref / v (0.35 m/s, the paper's) */
    marv_real min_reversing_share; /**< every element ahead must reverse at least this share of
                                        the last trailer's speed, else the margin shrinks
                                        (0.25) */
    marv_real gamma_ss_margin; /**< the curvature is capped where a steady reversing turn puts
                                    the largest hitch this far from the limit (30 deg: about
                                    1.7 1/m for the paper's chain) */
    marv_real kappa_rate;      /**< the curvature changes at most this per metre, 1/m^2 (4) */
    marv_real blend_e_near;              /**< the point law's share: whole within blend_e_near
                                              of the path (0.05 m), none beyond blend_e_far
                                              (0.20 m) */
    marv_real blend_e_far;               /**< see blend_e_near */
    marv_real blend_h_near;              /**< ... and within blend_h_near (10 deg) of the
                                              heading, none beyond blend_h_far (30 deg) */
    marv_real blend_h_far;               /**< see blend_h_near */
    uint32_t disabled;         /**< MARV_BEST_OFF_* parts switched off (the ablation; 0) */
} marv_best_params;

typedef enum { MARV_BEST_REVERSE = 0, MARV_BEST_FORWARD = 1 } marv_best_mode;

typedef struct {
    marv_best_params p;
    marv_best_mode mode;
    marv_real t_mode;   /**< time in the current mode, s */
    uint32_t recoveries;/**< forward recoveries started */
    marv_real last_scale; /**< the previous step's v / |speed| */
    marv_real last_kappa; /**< the previous step's curvature (REVERSE) */
    marv_real kappa_cap;  /**< the curvature cap of this chain (marv_best_curvature_for) */
    marv_real cap_limit;  /**< the jackknife limit it was computed for */
    int ready;
} marv_best;

/** What one step needs (all from the controller's estimate and path tracker). */
typedef struct {
    const marv_chain_params *chain;
    const marv_real *gamma;  /**< [1..N] */
    marv_real psi0;          /**< tractor and last-trailer headings, rad */
    marv_real psiN;          /**< tractor and last-trailer headings, rad */
    marv_real tx;            /**< unit tangent of the closest path point (increasing t) */
    marv_real ty;            /**< unit tangent of the closest path point (increasing t) */
    marv_real kappa;         /**< its curvature (+ = left as t increases), 1/m */
    marv_real cross_track;   /**< control point left of the tangent (+), m */
    marv_real speed;         /**< requested, signed: the direction along the path */
    marv_real u_max;         /**< the drive's limits (> 0) */
    marv_real w_max;         /**< the drive's limits (> 0) */
    marv_real jackknife_limit; /**< the supervisor's |gamma| limit, rad */
    marv_real dt;            /**< control period, s */
    int hold;                /**< 1: hold the end point of the path (no feed-forward speed) */
    int point_valid;         /**< 1: point_uN/wN hold the paper's point law for this step */
    marv_real point_uN;           /**< its references for the last trailer (eqs. 19-20) */
    marv_real point_wN;           /**< its references for the last trailer (eqs. 19-20) */
} marv_best_input;

typedef struct {
    marv_real u0;            /**< tractor kinematic references */
    marv_real w0;            /**< tractor kinematic references */
    marv_real uN;            /**< the last trailer's (REVERSE), 0 FORWARD */
    marv_real wN;            /**< the last trailer's (REVERSE), 0 FORWARD */
    marv_real margin;        /**< rad */
    marv_real speed_scale;   /**< v / |speed| */
    marv_real kappa;         /**< commanded curvature of the last trailer (REVERSE) */
    marv_real heading_error; /**< wrap(theta_d - theta), rad */
    marv_real offset;        /**< the control point left of the travel direction, m */
    marv_best_mode mode;
} marv_best_output;

/** The curvature of the last axle's path at which a steady reversing turn puts the chain's
 *  largest hitch angle at gamma_ss (rad); 0 for an invalid chain. */
marv_real marv_best_curvature_for(const marv_chain_params *chain, marv_real gamma_ss);

/** Defaults (above). */
int marv_best_default_params(marv_best_params *p);
/** @return MARV_OK, MARV_E_NULL, MARV_BEST_E_PARAM. */
int marv_best_validate(const marv_best_params *p);
/** Start in REVERSE. @return MARV_OK, MARV_E_NULL, MARV_BEST_E_PARAM. */
int marv_best_init(marv_best *b, const marv_best_params *p);
/** One step. @return MARV_OK, MARV_E_NULL, MARV_E_NONFINITE, or a chain module code. */
int marv_best_step(marv_best *b, const marv_best_input *in, marv_best_output *out);

#endif /* MARV_BEST_H */
