/* Supervisor: mode state machine, guards and command saturation. See marv_supervisor.h. */
#include "marv/marv_supervisor.h"

#include <stddef.h>

#include "marv/marv_math.h"

void marv_supervisor_default_params(marv_supervisor_params *p)
{
    if (p == NULL) {
        return;
    }
    p->jackknife_limit_rad = MARV_HALF_PI;
    p->predict_horizon_s = MARV_R(0.1);
    p->period_ms = 100u;
    p->stale_periods = 3u;
    p->saturation = MARV_SAT_CURVATURE;
    p->u_max_mps = MARV_R(0.75);
    /* 100 deg/s: the float of 100 * MARV_DEG2RAD, written out (in Q16.16 the product of the
     * rounded MARV_DEG2RAD would be 18 LSB, 1.6e-4, too large) */
    p->w_max_rps = MARV_R(1.74532925199432957692);
    p->u_plausible_mps = MARV_R(2.0);
    p->w_plausible_rps = MARV_R(6.0);
    p->u_standstill_mps = MARV_R(0.01);
    p->w_standstill_rps = MARV_R(0.02);
    p->hitch_residual_rad = MARV_R(0.15);
}

static int sup_positive(marv_real x) { return marv_isfinite(x) && marv_gt(x, MARV_R(0.0)); }

int marv_supervisor_init(marv_supervisor *s, const marv_supervisor_params *p)
{
    if (s == NULL || p == NULL) {
        return MARV_E_NULL;
    }
    if (!sup_positive(p->jackknife_limit_rad) || marv_gt(p->jackknife_limit_rad, MARV_PI)) {
        return MARV_SUP_E_JACKKNIFE_LIMIT;
    }
    if (!marv_isfinite(p->predict_horizon_s) || marv_lt(p->predict_horizon_s, MARV_R(0.0))) {
        return MARV_SUP_E_HORIZON;
    }
    if (p->period_ms == 0u) {
        return MARV_SUP_E_PERIOD;
    }
    if (p->stale_periods == 0u || p->stale_periods > 0x7FFFFFFFu / p->period_ms) {
        return MARV_SUP_E_STALE; /* the timeout must fit the wrap-safe elapsed time */
    }
    if (p->saturation != MARV_SAT_CURVATURE && p->saturation != MARV_SAT_OFF) {
        return MARV_SUP_E_SATURATION;
    }
    if (!sup_positive(p->u_max_mps)) {
        return MARV_SUP_E_U_MAX;
    }
    if (!sup_positive(p->w_max_rps)) {
        return MARV_SUP_E_W_MAX;
    }
    if (!sup_positive(p->u_plausible_mps) || !sup_positive(p->w_plausible_rps)) {
        return MARV_SUP_E_PLAUSIBLE;
    }
    if (!sup_positive(p->u_standstill_mps) || !sup_positive(p->w_standstill_rps)) {
        return MARV_SUP_E_STANDSTILL;
    }
    if (!marv_isfinite(p->hitch_residual_rad) || marv_lt(p->hitch_residual_rad, MARV_R(0.0))) {
        return MARV_SUP_E_RESIDUAL;
    }
    s->p = *p;
    s->mode = MARV_MODE_IDLE;
    s->faults = MARV_FAULT_NONE;
    s->rejected = 0u;
    return MARV_OK;
}

int marv_supervisor_start(marv_supervisor *s)
{
    if (s == NULL) {
        return MARV_E_NULL;
    }
    if (s->mode != MARV_MODE_IDLE) {
        return MARV_E_RANGE;
    }
    s->mode = MARV_MODE_FOLLOWING;
    return MARV_OK;
}

void marv_supervisor_request_stop(marv_supervisor *s)
{
    if (s == NULL) {
        return;
    }
    if (s->mode == MARV_MODE_FOLLOWING) {
        s->mode = MARV_MODE_STOPPING;
    } else if (s->mode == MARV_MODE_IDLE) {
        s->mode = MARV_MODE_DONE; /* never started: nothing to bring to rest */
    } else {
        /* STOPPING, DONE or FAULT already: the mode stays */
    }
}

void marv_supervisor_reset(marv_supervisor *s)
{
    if (s != NULL) {
        s->mode = MARV_MODE_IDLE;
        s->faults = MARV_FAULT_NONE;
    }
}

void marv_supervisor_trip(marv_supervisor *s, uint32_t faults)
{
    if (s != NULL && faults != MARV_FAULT_NONE) {
        s->faults |= faults;
        s->mode = MARV_MODE_FAULT;
    }
}

static uint32_t check_inputs(const marv_supervisor *s, uint32_t now_ms, const marv_supervisor_inputs *in)
{
    uint32_t f = MARV_FAULT_NONE;
    const uint32_t timeout = s->p.period_ms * s->p.stale_periods;
    int i;

    if (in->n_trailers < 1 || in->n_trailers > MARV_MAX_TRAILERS) {
        return MARV_FAULT_RANGE;
    }
    if (!in->have_wheel || marv_elapsed_ms(now_ms, in->wheel_time_ms) > timeout) {
        f |= MARV_FAULT_STALE_WHEEL;
    }
    if (!in->have_hitch || marv_elapsed_ms(now_ms, in->hitch_time_ms) > timeout) {
        f |= MARV_FAULT_STALE_HITCH;
    }
    if (!marv_isfinite(in->u0) || !marv_isfinite(in->w0)) {
        f |= MARV_FAULT_NONFINITE;
    } else if (marv_gt(marv_fabs(in->u0), s->p.u_plausible_mps) ||
               marv_gt(marv_fabs(in->w0), s->p.w_plausible_rps)) {
        f |= MARV_FAULT_RANGE;
    } else {
        /* finite and plausible velocities: no fault */
    }
    for (i = 1; i <= in->n_trailers; ++i) {
        const marv_real g = in->gamma[i];
        const marv_real gd = in->gamma_dot[i];
        if (!marv_isfinite(g) || !marv_isfinite(gd)) {
            f |= MARV_FAULT_NONFINITE;
            continue;
        }
        if (marv_gt(g, MARV_PI) || marv_lt(g, marv_neg(MARV_PI))) {
            f |= MARV_FAULT_RANGE;
            continue;
        }
        if (marv_ge(marv_fabs(g), s->p.jackknife_limit_rad)) {
            f |= MARV_FAULT_JACKKNIFE;
        } else if (marv_ge(marv_fabs(marv_add(g, marv_mul(gd, s->p.predict_horizon_s))),
                           s->p.jackknife_limit_rad)) {
            f |= MARV_FAULT_JACKKNIFE_PREDICTED;
        } else {
            /* neither jackknifed nor predicted to: no fault */
        }
        if (marv_gt(s->p.hitch_residual_rad, MARV_R(0.0))) {
            const marv_real r = in->hitch_residual[i];
            if (!marv_isfinite(r)) {
                f |= MARV_FAULT_NONFINITE;
            } else if (marv_ge(marv_fabs(r), s->p.hitch_residual_rad)) {
                f |= MARV_FAULT_HITCH_IMPLAUSIBLE;
            } else {
                /* a plausible hitch residual: no fault */
            }
        }
    }
    return f;
}

uint32_t marv_supervisor_check(marv_supervisor *s, uint32_t now_ms, const marv_supervisor_inputs *in)
{
    uint32_t f;
    if (s == NULL || in == NULL) {
        return MARV_FAULT_INTERNAL;
    }
    if (s->mode == MARV_MODE_IDLE || s->mode == MARV_MODE_DONE || s->mode == MARV_MODE_FAULT) {
        return MARV_FAULT_NONE;
    }
    f = check_inputs(s, now_ms, in);
    if (f != MARV_FAULT_NONE) {
        s->rejected++;
        marv_supervisor_trip(s, f);
        return f;
    }
    if (s->mode == MARV_MODE_STOPPING && marv_lt(marv_fabs(in->u0), s->p.u_standstill_mps) &&
        marv_lt(marv_fabs(in->w0), s->p.w_standstill_rps)) {
        s->mode = MARV_MODE_DONE;
    }
    return MARV_FAULT_NONE;
}

int marv_supervisor_saturate(const marv_supervisor *s, marv_real *u0, marv_real *w0)
{
    marv_real su;
    marv_real sw;
    marv_real scale;
    if (s == NULL || u0 == NULL || w0 == NULL) {
        return 0;
    }
    if (!marv_isfinite(*u0) || !marv_isfinite(*w0)) {
        *u0 = MARV_R(0.0);
        *w0 = MARV_R(0.0);
        return 1;
    }
    if (s->p.saturation == MARV_SAT_OFF) {
        /* no curvature-keeping scaling: the drive clamps each velocity to its own limits; the
         * output is still bounded, each component at its plausibility limit */
        const marv_real u = marv_clamp(*u0, marv_neg(s->p.u_plausible_mps), s->p.u_plausible_mps);
        const marv_real w = marv_clamp(*w0, marv_neg(s->p.w_plausible_rps), s->p.w_plausible_rps);
        /* cppcheck-suppress misra-c2012-10.3 ; the value of a C99 comparison (int 0 or 1) stored unchanged in an int flag: marv keeps its flags as int 0/1 throughout its interfaces, not bool */
        const int limited = marv_ne(u, *u0) || marv_ne(w, *w0);
        *u0 = u;
        *w0 = w;
        return limited;
    }
    /* One common factor <= 1 keeps the ratio w0/u0 (the curvature of the tractor's path).
     * The divisor |u0| > u_max > 0 (|w0| > w_max > 0): the quotient is in (0, 1). */
    su = marv_gt(marv_fabs(*u0), s->p.u_max_mps) ? marv_quot(s->p.u_max_mps, marv_fabs(*u0))
                                                 : MARV_R(1.0);
    sw = marv_gt(marv_fabs(*w0), s->p.w_max_rps) ? marv_quot(s->p.w_max_rps, marv_fabs(*w0))
                                                 : MARV_R(1.0);
    scale = marv_min(su, sw);
    if (marv_ge(scale, MARV_R(1.0))) {
        return 0;
    }
    *u0 = marv_mul(*u0, scale);
    *w0 = marv_mul(*w0, scale);
    return 1;
}

int marv_supervisor_enabled(const marv_supervisor *s)
{
    return s != NULL && (s->mode == MARV_MODE_FOLLOWING || s->mode == MARV_MODE_STOPPING);
}

int marv_supervisor_following(const marv_supervisor *s)
{
    return s != NULL && s->mode == MARV_MODE_FOLLOWING;
}
