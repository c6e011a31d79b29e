/* The method `best`: path following in reverse with a margin schedule, forward recovery.
 * See marv/marv_best.h. */
#include "marv/marv_best.h"

#include <string.h>

#include "marv/marv_kinematic.h"
#include "marv/marv_math.h"

#define PREDICT_STEPS 4
#define DRIVE_HEADROOM MARV_R(0.95)
#define U_ROOM MARV_R(0.8)
#define SCALE_RISE MARV_R(0.05)
/* The radius of a straight line (k = 0) in steady_max_gamma: 1e6 m; in fixed point the
 * range's top, 32767 m (1/k saturates there anyway for k < 3.1e-5 1/m) */
#if MARV_FIXED
#define STRAIGHT_R MARV_R(32767.0)
#else
#define STRAIGHT_R MARV_R(1e6)
#endif

int marv_best_default_params(marv_best_params *p)
{
    if (p == NULL) {
        return MARV_E_NULL;
    }
    p->kappa_max = MARV_R(2.0);
    p->kappa_min_frac = MARV_R(0.3);
    p->k_y = MARV_R(4.0);
    p->approach_max = marv_mul(MARV_R(60.0), MARV_DEG2RAD);
    p->k_theta = MARV_R(5.0);
    p->horizon_s = MARV_R(0.8);
    p->margin_full = marv_mul(MARV_R(20.0), MARV_DEG2RAD);
    p->margin_stop = marv_mul(MARV_R(6.0), MARV_DEG2RAD);
    p->min_speed_frac = MARV_R(0.3);
    p->fwd_speed = MARV_R(0.4);
    p->fwd_heading_on = marv_mul(MARV_R(135.0), MARV_DEG2RAD);
    p->fwd_done_heading = marv_mul(MARV_R(45.0), MARV_DEG2RAD);
    p->fwd_done_gamma = marv_mul(MARV_R(35.0), MARV_DEG2RAD);
    p->fwd_k = MARV_R(1.5);
    p->kappa_fwd = MARV_R(1.25);
    p->fwd_min_s = MARV_R(1.0);
    p->fwd_max_s = MARV_R(20.0);
    p->v_ref = MARV_R(0.35);
    p->gamma_ss_margin = marv_mul(MARV_R(30.0), MARV_DEG2RAD);
    p->kappa_rate = MARV_R(4.0);
    p->min_reversing_share = MARV_R(0.25);
    p->blend_e_near = MARV_R(0.05);
    p->blend_e_far = MARV_R(0.20);
    p->blend_h_near = marv_mul(MARV_R(10.0), MARV_DEG2RAD);
    p->blend_h_far = marv_mul(MARV_R(30.0), MARV_DEG2RAD);
    p->disabled = 0u;
    return MARV_OK;
}

static int pos(marv_real x) { return marv_isfinite(x) && marv_gt(x, MARV_R(0.0)); }

/* The ablation's switches are compiled in unless MARV_BEST_ABLATION is 0 (the Cortex-M
 * builds: they cost about 1 KiB of flash there, and only batch runs use them). */
#ifndef MARV_BEST_ABLATION
#define MARV_BEST_ABLATION 1
#endif
#if MARV_BEST_ABLATION
#define ABLATION_PARTS ((uint32_t)MARV_BEST_OFF_ALL)
#else
#define ABLATION_PARTS 0u
#endif

/* 1 when the ablation switched this part of the method off (marv_best_params.disabled) */
static int off(const marv_best_params *p, uint32_t part)
{
    return (p->disabled & part & ABLATION_PARTS) != 0u;
}

MARV_COLD int marv_best_validate(const marv_best_params *p)
{
    if (p == NULL) {
        return MARV_E_NULL;
    }
    if (!pos(p->kappa_max) || !pos(p->kappa_min_frac) ||
        marv_gt(p->kappa_min_frac, MARV_R(1.0)) ||
        !pos(p->k_y) || !pos(p->approach_max) || marv_gt(p->approach_max, MARV_HALF_PI) ||
        !pos(p->k_theta) || !pos(p->horizon_s) || !pos(p->margin_full) ||
        !pos(p->margin_stop) || !marv_lt(p->margin_stop, p->margin_full) ||
        !pos(p->min_speed_frac) || marv_gt(p->min_speed_frac, MARV_R(1.0)) ||
        !pos(p->fwd_speed) ||
        !pos(p->fwd_heading_on) || !pos(p->fwd_done_heading) ||
        !marv_lt(p->fwd_done_heading, p->fwd_heading_on) || !pos(p->fwd_done_gamma) ||
        !pos(p->fwd_k) || !pos(p->kappa_fwd) || !pos(p->fwd_min_s) ||
        !marv_lt(p->fwd_min_s, p->fwd_max_s) || !pos(p->blend_e_near) ||
        !marv_lt(p->blend_e_near, p->blend_e_far) || !pos(p->blend_h_near) ||
        !marv_lt(p->blend_h_near, p->blend_h_far) || !pos(p->v_ref) ||
        !pos(p->min_reversing_share) || marv_gt(p->min_reversing_share, MARV_R(1.0)) ||
        !pos(p->gamma_ss_margin) || !pos(p->kappa_rate) ||
        (p->disabled & ~ABLATION_PARTS) != 0u) { /* a part this build cannot switch off */
        return MARV_BEST_E_PARAM;
    }
    return MARV_OK;
}

/* The largest hitch angle of the chain in a steady reversing turn whose last axle runs on
 * curvature k: from the last trailer forwards, the hitch L_i ahead of axle i is at
 * r = sqrt(R_i^2 + L_i^2) from the centre, the axle ahead at R_{i-1} = sqrt(r^2 - Lh_{i-1}^2),
 * gamma_i = atan(L_i / R_i) + atan(Lh_{i-1} / R_{i-1}). */
static marv_real steady_max_gamma(const marv_chain_params *c, marv_real k)
{
    marv_real R = marv_div(MARV_R(1.0), marv_fabs(k), STRAIGHT_R);
    marv_real m = MARV_R(0.0);
    int i;
    for (i = c->n_trailers; i >= 1; --i) {
#if MARV_FIXED
        /* R^2 + L^2 saturates Q16.16 from 181 m on: the root of the lengths divided by
         * sc = max(1 m, R, L, Lh) (each square <= 1), times sc; the plain root when sc = 1 m */
        const marv_real sc = marv_max(marv_max(MARV_R(1.0), R), marv_max(c->L[i], c->Lh[i - 1]));
        const marv_real rs = marv_div(R, sc, MARV_R(0.0));
        const marv_real ls = marv_div(c->L[i], sc, MARV_R(0.0));
        const marv_real hs = marv_div(c->Lh[i - 1], sc, MARV_R(0.0));
        const marv_real R1 = marv_mul(
            sc, marv_sqrt(marv_max(marv_sub(marv_add(marv_mul(rs, rs), marv_mul(ls, ls)),
                                            marv_mul(hs, hs)),
                                   MARV_EPS)));
#else
        const marv_real r2 = marv_add(marv_mul(R, R), marv_mul(c->L[i], c->L[i]));
        /* floor 1e-6 m^2: MARV_EPS is that in float (1 LSB in fixed point) */
        const marv_real R1 =
            marv_sqrt(marv_max(marv_sub(r2, marv_mul(c->Lh[i - 1], c->Lh[i - 1])), MARV_EPS));
#endif
        const marv_real g = marv_add(marv_atan2(c->L[i], R), marv_atan2(c->Lh[i - 1], R1));
        m = marv_max(m, g);
        R = R1;
    }
    return m;
}

MARV_COLD marv_real marv_best_curvature_for(const marv_chain_params *chain, marv_real gamma_ss)
{
    marv_real lo = MARV_R(0.0);
    marv_real hi = MARV_R(10.0);
    int k;
    if (chain == NULL || marv_chain_validate(chain) != MARV_OK ||
        !marv_gt(gamma_ss, MARV_R(0.0))) {
        return MARV_R(0.0);
    }
    for (k = 0; k < 30; ++k) { /* bisection: steady_max_gamma grows with the curvature */
        const marv_real mid = marv_mul(MARV_R(0.5), marv_add(lo, hi));
        if (marv_gt(steady_max_gamma(chain, mid), gamma_ss)) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    return lo;
}

int marv_best_init(marv_best *b, const marv_best_params *p)
{
    int rc;
    if (b == NULL || p == NULL) {
        return MARV_E_NULL;
    }
    (void)memset(b, 0, sizeof(*b));
    rc = marv_best_validate(p);
    if (rc != MARV_OK) {
        return rc;
    }
    b->p = *p;
    b->mode = MARV_BEST_REVERSE;
    b->ready = 1;
    return MARV_OK;
}

/* The hitch angles after `horizon` under the last trailer's (uN, wN), and the largest |gamma|
 * now and then. */
static int predict_max_gamma(const marv_chain_params *chain, const marv_real *gamma,
                             marv_real uN, marv_real wN, marv_real horizon, marv_real *gmax)
{
    marv_real g[MARV_MAX_TRAILERS + 1];
    marv_chain_vel v;
    /* horizon_s is validated finite and > 0: marv_div is horizon / 4 exactly in float */
    const marv_real h = marv_quot(horizon, marv_from_int(PREDICT_STEPS));
    int i;
    int k;
    const int n = chain->n_trailers;
    marv_real m = MARV_R(0.0);
    g[0] = MARV_R(0.0);
    for (i = 1; i <= n; ++i) {
        g[i] = gamma[i];
        m = marv_max(m, marv_fabs(g[i]));
    }
    for (k = 0; k < PREDICT_STEPS; ++k) {
        const int rc = marv_chain_vel_backward(chain, g, uN, wN, &v);
        if (rc != MARV_OK) {
            return rc;
        }
        for (i = 1; i <= n; ++i) {
            g[i] = marv_add(g[i], marv_mul(marv_sub(v.w[i - 1], v.w[i]), h));
        }
    }
    for (i = 1; i <= n; ++i) {
        m = marv_max(m, marv_fabs(g[i]));
    }
    *gmax = m;
    return MARV_OK;
}

/* How far every element ahead of the last trailer is from not reversing any more: the least
 * -u_i / |u_N| (i < N) under the last trailer's (uN, wN). An element that moves forwards
 * while the chain reverses has unstable hitch dynamics behind it. */
static int reversing_share(const marv_chain_params *chain, const marv_real *gamma, marv_real uN,
                           marv_real wN, marv_real *share)
{
    marv_chain_vel v;
    int i;
    int rc = marv_chain_vel_backward(chain, gamma, uN, wN, &v);
    marv_real m = MARV_R(1.0);
    if (rc != MARV_OK) {
        return rc;
    }
    for (i = 0; i < chain->n_trailers; ++i) {
        m = marv_min(m, marv_div(marv_neg(v.u[i]), marv_fabs(uN), MARV_R(1.0)));
    }
    *share = m;
    return MARV_OK;
}

static marv_real ramp(marv_real x, marv_real lo, marv_real hi, marv_real floor_v)
{
    /* 0 at lo, 1 at hi, clamped to [floor_v, 1] */
    return marv_clamp(marv_div(marv_sub(x, lo), marv_sub(hi, lo), MARV_R(1.0)), floor_v,
                      MARV_R(1.0));
}

int marv_best_step(marv_best *b, const marv_best_input *in, marv_best_output *out)
{
    const marv_best_params *p;
    marv_real sgn;
    marv_real theta_p;
    marv_real e;
    marv_real theta_d;
    marv_real theta;
    marv_real e_theta;
    marv_real kappa_p;
    marv_real gmax;
    marv_real margin;
    marv_real klim;
    marv_real s;
    marv_real v;
    marv_real kappa;
    marv_real uN;
    marv_real wN;
    marv_real u0;
    marv_real w0;
    marv_real scale;
    marv_real u_cap;
    marv_real k_theta;
    marv_real approach;
    marv_real kmax;
    marv_real max_gamma_now = MARV_R(0.0);
    int rc;
    int i;
    if (b == NULL || in == NULL || out == NULL || in->chain == NULL || in->gamma == NULL) {
        return MARV_E_NULL;
    }
    (void)memset(out, 0, sizeof(*out));
    if (!b->ready) {
        return MARV_E_NULL;
    }
    p = &b->p;
    if (!marv_isfinite(in->psi0) || !marv_isfinite(in->psiN) || !marv_isfinite(in->tx) ||
        !marv_isfinite(in->ty) || !marv_isfinite(in->kappa) ||
        !marv_isfinite(in->cross_track) || !marv_isfinite(in->speed) || !pos(in->dt)) {
        return MARV_E_NONFINITE;
    }
    for (i = 1; i <= in->chain->n_trailers; ++i) {
        max_gamma_now = marv_max(max_gamma_now, marv_fabs(in->gamma[i]));
    }

    /* the path as the chain must follow it: direction of travel, offset to its left */
    sgn = marv_lt(in->speed, MARV_R(0.0)) ? MARV_R(-1.0) : MARV_R(1.0);
    theta_p = marv_atan2(marv_mul(sgn, in->ty), marv_mul(sgn, in->tx));
    e = marv_mul(sgn, in->cross_track);
    kappa_p = in->hold ? MARV_R(0.0) : marv_mul(sgn, in->kappa);
    /* the law's bandwidth in time grows with the speed (v times the gains): above v_ref the
     * heading gain and the approach angle shrink with v_ref / v, so the chain is not asked to
     * swing faster than at v_ref */
    {
        const marv_real fv =
            off(p, MARV_BEST_OFF_GAIN_SCALE)
                ? MARV_R(1.0)
                : marv_clamp(marv_div(p->v_ref, marv_fabs(in->speed), MARV_R(1.0)), MARV_R(0.3),
                             MARV_R(1.0));
        k_theta = marv_mul(p->k_theta, fv);
        approach = marv_mul(p->approach_max, marv_max(fv, MARV_R(0.5)));
    }
    theta_d = marv_wrap_angle(marv_sub(theta_p,
                                       marv_clamp(marv_atan2(marv_mul(p->k_y, e), MARV_R(1.0)),
                                                  marv_neg(approach), approach)));
    theta = marv_wrap_angle(marv_add(in->psiN, MARV_PI)); /* the reversing chain moves this way */
    /* the control point, b ahead of the axle in the motion, moves at atan(b kappa) from theta
     * when the trailer turns with curvature kappa; with the path's curvature that is where
     * the point goes in steady state, so the heading error is taken from there (else the
     * point settles b kappa / k_y off a curve) */
    if (off(p, MARV_BEST_OFF_POINT_DIR) != 0) {
        e_theta = marv_wrap_angle(marv_sub(theta_d, theta));
    } else {
        const marv_real bk =
            marv_clamp(marv_mul(in->chain->b, kappa_p), MARV_R(-0.95), MARV_R(0.95));
        const marv_real ck =
            marv_sqrt(marv_sub(MARV_R(1.0), marv_mul(bk, bk))); /* >= 0.31 by the clamp */
        /* the point on radius R, the axle on sqrt(R^2 - b^2): the point's velocity is
         * asin(b / R) = atan2(b k, sqrt(1 - (b k)^2)) from the axle's heading */
        e_theta = marv_wrap_angle(marv_sub(marv_sub(theta_d, theta), marv_atan2(bk, ck)));
        /* the axle turns on the smaller radius sqrt(R^2 - b^2) */
        kappa_p = marv_div(kappa_p, ck, kappa_p);
    }

    /* REVERSE: the curvature law, its margin, the schedule. The path's own curvature is
     * what the chain has to hold in steady state; the margin cuts the correction on top of it
     * (and, below margin_stop, the recovery takes over). The curvature is bounded by what the
     * chain holds with every hitch within gamma_ss_margin of the limit in a steady turn, and
     * it changes at most kappa_rate per metre travelled (a fast change of the last trailer's
     * curvature swings the hitches ahead of it past their new equilibrium) */
    if (marv_le(b->kappa_cap, MARV_R(0.0)) || marv_ne(b->cap_limit, in->jackknife_limit)) {
        b->kappa_cap = marv_min(p->kappa_max,
                                marv_best_curvature_for(in->chain, marv_sub(in->jackknife_limit,
                                                                            p->gamma_ss_margin)));
        b->cap_limit = in->jackknife_limit;
    }
    kmax = off(p, MARV_BEST_OFF_CAP) ? p->kappa_max : b->kappa_cap;
    kappa = marv_clamp(marv_add(kappa_p, marv_mul(k_theta, e_theta)), marv_neg(kmax), kmax);
    v = marv_fabs(in->speed);
    /* near the path the paper's point law (exact for the point, the tightest tracking) takes
     * over, blended in as the errors shrink; its curvature is bounded like the rest */
    {
        const marv_real lam =
            marv_mul(marv_sub(MARV_R(1.0),
                              ramp(marv_fabs(e), p->blend_e_near, p->blend_e_far, MARV_R(0.0))),
                     marv_sub(MARV_R(1.0), ramp(marv_fabs(e_theta), p->blend_h_near,
                                                p->blend_h_far, MARV_R(0.0))));
        const marv_real kpt = marv_lt(in->point_uN, marv_neg(MARV_R(1e-3)))
                                  ? marv_div(in->point_wN, marv_neg(in->point_uN), kappa)
                                  : kappa;
        if (in->point_valid && marv_gt(lam, MARV_R(0.0)) && !off(p, MARV_BEST_OFF_BLEND)) {
            kappa = marv_clamp(marv_add(marv_mul(lam, kpt),
                                        marv_mul(marv_sub(MARV_R(1.0), lam), kappa)),
                               marv_neg(kmax), kmax);
        }
    }
    if (!off(p, MARV_BEST_OFF_RATE)) {
        const marv_real dk = marv_mul(marv_mul(p->kappa_rate, v), in->dt);
        kappa = marv_clamp(kappa, marv_sub(b->last_kappa, dk), marv_add(b->last_kappa, dk));
    }
    uN = marv_neg(v);
    wN = marv_mul(v, kappa);
    if (off(p, MARV_BEST_OFF_PREDICT) != 0) {
        gmax = max_gamma_now;
    } else {
        rc = predict_max_gamma(in->chain, in->gamma, uN, wN, p->horizon_s, &gmax);
        if (rc != MARV_OK) {
            return rc;
        }
    }
    margin = marv_sub(in->jackknife_limit, gmax);
    if (!off(p, MARV_BEST_OFF_SHARE)) {
        marv_real share;
        rc = reversing_share(in->chain, in->gamma, uN, wN, &share);
        if (rc != MARV_OK) {
            return rc;
        }
        /* below min_reversing_share the margin counts as going, down to none at 0 */
        if (marv_lt(share, p->min_reversing_share)) {
            margin = marv_min(margin,
                              marv_mul(p->margin_full,
                                       marv_div(share, p->min_reversing_share, MARV_R(0.0))));
        }
    }
    klim = off(p, MARV_BEST_OFF_SCHEDULE)
               ? MARV_R(1.0)
               : ramp(margin, MARV_R(0.0), p->margin_full, p->kappa_min_frac);
    kappa = marv_clamp(marv_add(kappa_p, marv_mul(klim, marv_sub(kappa, kappa_p))),
                       marv_neg(kmax), kmax);
    s = off(p, MARV_BEST_OFF_SPEED) ? MARV_R(1.0)
                                    : ramp(margin, p->margin_stop, p->margin_full,
                                           p->min_speed_frac);

    /* the mode */
    /* (fixed point: saturates at 32768 s, 9 h in one mode; only the FORWARD mode reads it) */
    b->t_mode = marv_add(b->t_mode, in->dt);
    if (b->mode == MARV_BEST_REVERSE) {
        if (!off(p, MARV_BEST_OFF_RECOVERY) &&
            (marv_lt(margin, p->margin_stop) || marv_gt(marv_fabs(e_theta), p->fwd_heading_on))) {
            b->mode = MARV_BEST_FORWARD;
            b->t_mode = MARV_R(0.0);
            b->recoveries++;
            b->last_scale = MARV_R(0.0); /* reversing again starts softly */
            b->last_kappa = MARV_R(0.0);

        }
    } else {
        /* back to reversing once the reverse law can take the chain from here: facing the
         * path within fwd_done_heading (the same error that started the recovery, so there is
         * a hysteresis of fwd_heading_on - fwd_done_heading), and the margin whole */
        /* cppcheck-suppress misra-c2012-10.3 ; the value of a C99 comparison (int 0 or 1) stored unchanged in an int flag: marv keeps its flags as int 0/1 throughout its interfaces, not bool */
        const int aligned = marv_lt(marv_fabs(e_theta), p->fwd_done_heading) &&
                            marv_ge(margin, p->margin_full) &&
                            marv_lt(max_gamma_now, p->fwd_done_gamma);
        if ((aligned && marv_ge(b->t_mode, p->fwd_min_s)) || marv_ge(b->t_mode, p->fwd_max_s)) {
            b->mode = MARV_BEST_REVERSE;
            b->t_mode = MARV_R(0.0);
        }
    }
    out->mode = b->mode;
    out->margin = margin;
    out->heading_error = e_theta;
    out->offset = e;

    if (b->mode == MARV_BEST_FORWARD) {
        /* the tractor forward, turning to the heading the chain needs to reverse along the
         * path; the chain straightens behind it */
        const marv_real h = marv_wrap_angle(marv_add(theta_d, MARV_PI));
        const marv_real vf = marv_min(p->fwd_speed, in->u_max);
        u0 = vf;
        w0 = marv_clamp(marv_mul(p->fwd_k, marv_wrap_angle(marv_sub(h, in->psi0))),
                        marv_mul(marv_neg(p->kappa_fwd), vf), marv_mul(p->kappa_fwd, vf));
        if (marv_gt(marv_fabs(w0), in->w_max)) {
            w0 = marv_clamp(w0, marv_neg(in->w_max), in->w_max);
        }
        out->u0 = u0;
        out->w0 = w0;
        out->speed_scale = marv_div(vf, v, MARV_R(0.0));
        return MARV_OK;
    }

    v = marv_mul(v, s);
    uN = marv_neg(v);
    wN = marv_mul(v, kappa);
    rc = marv_kin_to_tractor(in->chain, in->gamma, uN, wN, &u0, &w0, NULL);
    if (rc != MARV_OK) {
        return rc;
    }
    /* the drive's limits, with headroom for the dynamic compensator's corrections: every
     * velocity scales with v at a given curvature */
    scale = MARV_R(1.0);
    /* the tractor's speed keeps U_ROOM of the drive's limit for the compensator, unless the
     * requested speed itself needs more (then DRIVE_HEADROOM) */
    u_cap = marv_max(marv_mul(U_ROOM, in->u_max),
                     marv_min(marv_mul(DRIVE_HEADROOM, in->u_max), marv_fabs(in->speed)));
    /* with the drive part off, the controller's final saturation clips (keeping the
     * curvature); otherwise a tractor speed above u_cap scales the whole step down */
    if ((off(p, MARV_BEST_OFF_DRIVE) == 0) && marv_gt(marv_fabs(u0), u_cap)) {
        scale = marv_min(scale, marv_div(u_cap, marv_fabs(u0), MARV_R(1.0)));
    }
    if (!off(p, MARV_BEST_OFF_DRIVE) &&
        marv_gt(marv_fabs(w0), marv_mul(DRIVE_HEADROOM, in->w_max))) {
        scale = marv_min(scale, marv_div(marv_mul(DRIVE_HEADROOM, in->w_max), marv_fabs(w0),
                                         MARV_R(1.0)));
    }
    /* the speed rises at most SCALE_RISE a step (falls at once): a jump of the reference is a
     * spike of the compensator's derivative term */
    if (marv_gt(marv_mul(scale, s), marv_add(b->last_scale, SCALE_RISE))) {
        scale = marv_div(marv_add(b->last_scale, SCALE_RISE), s, scale);
    }
    b->last_scale = marv_mul(scale, s);
    out->u0 = marv_mul(u0, scale);
    out->w0 = marv_mul(w0, scale);
    out->uN = marv_mul(uN, scale);
    out->wN = marv_mul(wN, scale);
    out->kappa = kappa;
    out->speed_scale = marv_mul(s, scale);
    b->last_kappa = kappa;
    return MARV_OK;
}
