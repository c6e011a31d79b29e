/**
 * @file marv_dynamic.c
 * @brief Dynamic compensator of the tractor, eqs. (21)-(25) (see marv_dynamic.h).
 */
#include "marv/marv_dynamic.h"

#include <string.h>

#include "marv/marv_math.h"

static int dyn_positive(marv_real v)
{
    return (marv_isfinite(v) && marv_gt(v, MARV_R(0.0))) ? 1 : 0;
}

int marv_dyn_default_params(marv_dyn_params *p)
{
    if (p == NULL) {
        return MARV_E_NULL;
    }
    /* eq. (13) */
    p->theta1 = MARV_R(0.23882);
    p->theta2 = MARV_R(0.23938);
    p->theta3 = MARV_R(0.0038418);
    p->theta4 = MARV_R(0.9435);
    p->theta5 = MARV_R(-0.007849);
    p->theta6 = MARV_R(0.92249);
    p->ku = MARV_R(4.0);
    p->kw = MARV_R(4.0);
    p->dt = MARV_R(0.1);
    p->deriv_tau = MARV_R(0.0);
    return MARV_OK;
}

int marv_dyn_validate(const marv_dyn_params *p)
{
    if (p == NULL) {
        return MARV_E_NULL;
    }
    if (!dyn_positive(p->theta1)) {
        return MARV_DYN_E_THETA1;
    }
    if (!dyn_positive(p->theta2)) {
        return MARV_DYN_E_THETA2;
    }
    if (!marv_isfinite(p->theta3)) {
        return MARV_DYN_E_THETA3;
    }
    if (!marv_isfinite(p->theta4)) {
        return MARV_DYN_E_THETA4;
    }
    if (!marv_isfinite(p->theta5)) {
        return MARV_DYN_E_THETA5;
    }
    if (!marv_isfinite(p->theta6)) {
        return MARV_DYN_E_THETA6;
    }
    if (!dyn_positive(p->ku)) {
        return MARV_DYN_E_KU;
    }
    if (!dyn_positive(p->kw)) {
        return MARV_DYN_E_KW;
    }
    if (!dyn_positive(p->dt)) {
        return MARV_DYN_E_DT;
    }
    if (!marv_isfinite(p->deriv_tau) || !marv_ge(p->deriv_tau, MARV_R(0.0))) {
        return MARV_DYN_E_TAU;
    }
    return MARV_OK;
}

int marv_dyn_init(marv_dyn *d, const marv_dyn_params *p)
{
    int rc;
    if (d == NULL) {
        return MARV_E_NULL;
    }
    (void)memset(d, 0, sizeof(*d));
    rc = marv_dyn_validate(p);
    if (rc != MARV_OK) {
        return rc;
    }
    d->p = *p;
    d->ready = 1;
    return MARV_OK;
}

void marv_dyn_reset(marv_dyn *d)
{
    if (d == NULL) {
        return;
    }
    d->u_ref_prev = MARV_R(0.0);
    d->w_ref_prev = MARV_R(0.0);
    d->du_f = MARV_R(0.0);
    d->dw_f = MARV_R(0.0);
    d->primed = 0;
}

int marv_dyn_law(const marv_dyn_params *p, marv_real du_ref, marv_real dw_ref,
                 marv_real u_ref_k, marv_real w_ref_k, marv_real u0, marv_real w0, marv_real ku,
                 marv_real kw, marv_dyn_output *out)
{
    int rc;
    marv_real d1;
    marv_real d2;
    marv_real uc;
    marv_real wc;
    if (out == NULL) {
        return MARV_E_NULL;
    }
    (void)memset(out, 0, sizeof(*out));
    rc = marv_dyn_validate(p);
    if (rc != MARV_OK) {
        return rc;
    }
    if (!dyn_positive(ku)) {
        return MARV_DYN_E_KU;
    }
    if (!dyn_positive(kw)) {
        return MARV_DYN_E_KW;
    }
    if (!marv_isfinite(du_ref) || !marv_isfinite(dw_ref) || !marv_isfinite(u_ref_k) ||
        !marv_isfinite(w_ref_k) || !marv_isfinite(u0) || !marv_isfinite(w0)) {
        return MARV_E_NONFINITE;
    }
    d1 = marv_add(du_ref, marv_mul(ku, marv_sub(u_ref_k, u0))); /* eqs. (22), (24) */
    d2 = marv_add(dw_ref, marv_mul(kw, marv_sub(w_ref_k, w0))); /* eqs. (23), (25) */
    uc = marv_add(marv_sub(marv_mul(p->theta1, d1), marv_mul(marv_mul(p->theta3, w0), w0)),
                  marv_mul(p->theta4, u0)); /* eq. (21), row 1 */
    wc = marv_add(marv_add(marv_mul(p->theta2, d2), marv_mul(marv_mul(p->theta5, u0), w0)),
                  marv_mul(p->theta6, w0)); /* eq. (21), row 2 */
    if (!marv_isfinite(d1) || !marv_isfinite(d2) || !marv_isfinite(uc) || !marv_isfinite(wc)) {
        return MARV_E_NONFINITE;
    }
    out->u0_ref = uc;
    out->w0_ref = wc;
    out->du_ref = du_ref;
    out->dw_ref = dw_ref;
    out->delta1 = d1;
    out->delta2 = d2;
    return MARV_OK;
}

int marv_dyn_step(marv_dyn *d, marv_real u_ref_k, marv_real w_ref_k, marv_real u0,
                  marv_real w0, marv_real ku, marv_real kw, marv_dyn_output *out)
{
    marv_real du;
    marv_real dw;
    int rc;
    if (out == NULL) {
        return MARV_E_NULL;
    }
    (void)memset(out, 0, sizeof(*out));
    if (d == NULL) {
        return MARV_E_NULL;
    }
    if (d->ready != 1) {
        return MARV_DYN_E_NOT_INIT;
    }
    if (!marv_isfinite(u_ref_k) || !marv_isfinite(w_ref_k)) {
        return MARV_E_NONFINITE;
    }
    if (d->primed != 0) {
        /* backward finite difference over the control period */
        const marv_real raw_u = marv_div(marv_sub(u_ref_k, d->u_ref_prev), d->p.dt, MARV_R(0.0));
        const marv_real raw_w = marv_div(marv_sub(w_ref_k, d->w_ref_prev), d->p.dt, MARV_R(0.0));
        if (marv_gt(d->p.deriv_tau, MARV_R(0.0))) {
            /* first-order low-pass, a = dt / (tau + dt) in (0, 1) */
            const marv_real a =
                marv_div(d->p.dt, marv_add(d->p.deriv_tau, d->p.dt), MARV_R(1.0));
            du = marv_add(d->du_f, marv_mul(a, marv_sub(raw_u, d->du_f)));
            dw = marv_add(d->dw_f, marv_mul(a, marv_sub(raw_w, d->dw_f)));
        } else {
            du = raw_u;
            dw = raw_w;
        }
    } else {
        du = MARV_R(0.0); /* first step after init/reset */
        dw = MARV_R(0.0);
    }
    rc = marv_dyn_law(&d->p, du, dw, u_ref_k, w_ref_k, u0, w0, ku, kw, out);
    if (rc != MARV_OK) {
        return rc; /* state untouched */
    }
    d->du_f = du;
    d->dw_f = dw;
    d->u_ref_prev = u_ref_k;
    d->w_ref_prev = w_ref_k;
    d->primed = 1;
    return MARV_OK;
}
