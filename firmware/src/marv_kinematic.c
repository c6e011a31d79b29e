/**
 * @file marv_kinematic.c
 * @brief Kinematic controller of the control point, eqs. (15)-(20) (see marv_kinematic.h).
 */
#include "marv/marv_kinematic.h"
#include "marv_chain_trusted.h"

#include <string.h>

#include "marv/marv_math.h"

int marv_kin_default_params(marv_kin_params *p)
{
    if (p == NULL) {
        return MARV_E_NULL;
    }
    p->K1 = MARV_R(0.8);
    p->K2 = MARV_R(0.8);
    p->b = MARV_R(0.20);
    p->alpha = MARV_PI;
    return MARV_OK;
}

int marv_kin_validate(const marv_kin_params *p)
{
    if (p == NULL) {
        return MARV_E_NULL;
    }
    if (!marv_isfinite(p->K1) || !marv_gt(p->K1, MARV_R(0.0))) {
        return MARV_KIN_E_K1;
    }
    if (!marv_isfinite(p->K2) || !marv_gt(p->K2, MARV_R(0.0))) {
        return MARV_KIN_E_K2;
    }
    if (!marv_isfinite(p->b) || !marv_ge(p->b, MARV_KIN_MIN_B)) {
        return MARV_KIN_E_B;
    }
    if (!marv_isfinite(p->alpha)) {
        return MARV_KIN_E_ALPHA;
    }
    if (!marv_ge(marv_fabs(marv_cos(p->alpha)), MARV_KIN_MIN_COS_ALPHA)) {
        return MARV_KIN_E_ALPHA_SINGULAR;
    }
    return MARV_OK;
}

int marv_kin_law(const marv_kin_params *p, const marv_kin_input *in, marv_kin_output *out)
{
    int rc;
    marv_real c;
    marv_real s;
    marv_real bc;
    marv_real vx;
    marv_real vy;
    marv_real vpsi;
    marv_real u;
    if (out == NULL) {
        return MARV_E_NULL;
    }
    (void)memset(out, 0, sizeof(*out));
    if (p == NULL || in == NULL) {
        return MARV_E_NULL;
    }
    rc = marv_kin_validate(p);
    if (rc != MARV_OK) {
        return rc;
    }
    if (!marv_isfinite(in->xc) || !marv_isfinite(in->yc) || !marv_isfinite(in->psi_N) ||
        !marv_isfinite(in->xd) || !marv_isfinite(in->yd) || !marv_isfinite(in->xd_dot) ||
        !marv_isfinite(in->yd_dot)) {
        return MARV_E_NONFINITE;
    }
    marv_sincos(in->psi_N, &s, &c);
    bc = marv_mul(p->b, marv_cos(p->alpha)); /* |bc| >= MIN_B * MIN_COS_ALPHA >> MARV_EPS */

    vx = marv_add(in->xd_dot, marv_mul(p->K1, marv_tanh(marv_mul(p->K2, marv_sub(in->xd, in->xc))))); /* (16) */
    vy = marv_add(in->yd_dot, marv_mul(p->K1, marv_tanh(marv_mul(p->K2, marv_sub(in->yd, in->yc))))); /* (17) */
    vpsi = marv_div(marv_add(marv_mul(marv_neg(vx), s), marv_mul(vy, c)), bc, MARV_R(0.0)); /* (18) */
    u = marv_add(marv_add(marv_mul(vx, c), marv_mul(vy, s)),
                 marv_mul(marv_mul(vpsi, p->b), marv_sin(p->alpha))); /* eq. (19) */

    if (!marv_isfinite(vx) || !marv_isfinite(vy) || !marv_isfinite(vpsi) ||
        !marv_isfinite(u)) {
        return MARV_E_NONFINITE;
    }
    out->Vx = vx;
    out->Vy = vy;
    out->Vpsi = vpsi;
    out->u_N_ref = u;
    out->w_N_ref = vpsi; /* eq. (20) */
    return MARV_OK;
}

static int to_tractor_impl(const marv_chain_params *chain, const marv_real gamma[],
                           marv_real u_N_ref, marv_real w_N_ref, marv_real *u0_ref,
                           marv_real *w0_ref, marv_chain_vel *all, int check)
{
    marv_chain_vel v;
    int rc;
    if (u0_ref == NULL || w0_ref == NULL) {
        if (all != NULL) {
            (void)memset(all, 0, sizeof(*all));
        }
        return MARV_E_NULL;
    }
    /* eqs. (8)-(11), generalised to N trailers */
    if (check != 0) {
        rc = marv_chain_vel_backward(chain, gamma, u_N_ref, w_N_ref, &v);
    } else {
        rc = marv_chain_vel_backward_trusted(chain, gamma, u_N_ref, w_N_ref, &v);
    }
    if (rc != MARV_OK) {
        (void)memset(&v, 0, sizeof(v));
    }
    *u0_ref = v.u[0];
    *w0_ref = v.w[0];
    if (all != NULL) {
        *all = v;
    }
    return rc;
}

int marv_kin_to_tractor(const marv_chain_params *chain, const marv_real gamma[],
                        marv_real u_N_ref, marv_real w_N_ref, marv_real *u0_ref,
                        marv_real *w0_ref, marv_chain_vel *all)
{
    return to_tractor_impl(chain, gamma, u_N_ref, w_N_ref, u0_ref, w0_ref, all, 1);
}

int marv_kin_to_tractor_trusted(const marv_chain_params *chain, const marv_real gamma[],
                                marv_real u_N_ref, marv_real w_N_ref, marv_real *u0_ref,
                                marv_real *w0_ref, marv_chain_vel *all)
{
    return to_tractor_impl(chain, gamma, u_N_ref, w_N_ref, u0_ref, w0_ref, all, 0);
}
