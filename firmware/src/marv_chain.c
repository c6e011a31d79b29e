/**
 * @file marv_chain.c
 * @brief Chain geometry and velocity transmission (see marv_chain.h).
 */
#include "marv/marv_chain.h"
#include "marv_chain_trusted.h"

#include <string.h>

#include "marv/marv_math.h"

static int length_ok(marv_real v)
{
    return (marv_isfinite(v) && marv_ge(v, MARV_CHAIN_MIN_LENGTH) &&
            marv_le(v, MARV_CHAIN_MAX_LENGTH)) ? 1 : 0;
}

int marv_chain_default_params(marv_chain_params *p)
{
    if (p == NULL) {
        return MARV_E_NULL;
    }
    (void)memset(p, 0, sizeof(*p));
    p->n_trailers = 2;
    p->Lh[0] = MARV_R(0.30);  /* L0 */
    p->L[1] = MARV_R(0.455);  /* L1 */
    p->Lh[1] = MARV_R(0.28);  /* L1_0 */
    p->L[2] = MARV_R(0.455);  /* L2 */
    p->b = MARV_R(0.20);
    p->track_m = MARV_R(0.33);
    p->wheel_radius_m = MARV_R(0.0975);
    return MARV_OK;
}

int marv_chain_validate(const marv_chain_params *p)
{
    int i;
    if (p == NULL) {
        return MARV_E_NULL;
    }
    if (p->n_trailers < 1 || p->n_trailers > MARV_MAX_TRAILERS) {
        return MARV_CHAIN_E_N;
    }
    for (i = 1; i <= p->n_trailers; ++i) {
        if (!length_ok(p->L[i])) {
            return MARV_CHAIN_E_L(i);
        }
    }
    for (i = 0; i < p->n_trailers; ++i) {
        if (!marv_isfinite(p->Lh[i]) || marv_lt(p->Lh[i], MARV_R(0.0)) ||
            marv_gt(p->Lh[i], MARV_CHAIN_MAX_LENGTH)) {
            return MARV_CHAIN_E_LH(i);
        }
        if (marv_lt(p->Lh[i], MARV_CHAIN_MIN_LENGTH)) {
            return MARV_CHAIN_E_LH_ONAXLE(i);
        }
    }
    if (!length_ok(p->b)) {
        return MARV_CHAIN_E_B;
    }
    if (!length_ok(p->track_m)) {
        return MARV_CHAIN_E_TRACK;
    }
    if (!length_ok(p->wheel_radius_m)) {
        return MARV_CHAIN_E_WHEEL;
    }
    return MARV_OK;
}

/* Non-zero when gamma[1..n] are all finite. */
static int gammas_finite(const marv_real gamma[], int n)
{
    int i;
    for (i = 1; i <= n; ++i) {
        if (!marv_isfinite(gamma[i])) {
            return 0;
        }
    }
    return 1;
}

static int poses_impl(const marv_chain_params *p, const marv_pose *tractor, const marv_real gamma[],
                      marv_real alpha, marv_chain_poses *out, int check)
{
    int i;
    int rc;
    if (out == NULL) {
        return MARV_E_NULL;
    }
    (void)memset(out, 0, sizeof(*out));
    if (p == NULL || tractor == NULL || gamma == NULL) {
        return MARV_E_NULL;
    }
    rc = (check != 0) ? marv_chain_validate(p) : MARV_OK;
    if (rc != MARV_OK) {
        return rc;
    }
    if (!marv_isfinite(tractor->x) || !marv_isfinite(tractor->y) ||
        !marv_isfinite(tractor->psi) || !marv_isfinite(alpha) ||
        !gammas_finite(gamma, p->n_trailers)) {
        return MARV_E_NONFINITE;
    }
    out->elem[0].x = tractor->x;
    out->elem[0].y = tractor->y;
    out->elem[0].psi = marv_wrap_angle(tractor->psi);
    for (i = 1; i <= p->n_trailers; ++i) {
        const marv_pose *prev = &out->elem[i - 1];
        marv_pose *cur = &out->elem[i];
        marv_real sp;
        marv_real cp;
        cur->psi = marv_wrap_angle(marv_sub(prev->psi, gamma[i])); /* eqs. (5)-(6) */
        /* hitch of trailer i, Lh[i-1] behind the axle of element i-1 */
        marv_sincos(prev->psi, &sp, &cp);
        out->hitch_x[i] = marv_sub(prev->x, marv_mul(p->Lh[i - 1], cp));
        out->hitch_y[i] = marv_sub(prev->y, marv_mul(p->Lh[i - 1], sp));
        /* eqs. (1)-(2) generalised: axle of trailer i, L[i] behind its hitch */
        marv_sincos(cur->psi, &sp, &cp);
        cur->x = marv_sub(out->hitch_x[i], marv_mul(p->L[i], cp));
        cur->y = marv_sub(out->hitch_y[i], marv_mul(p->L[i], sp));
    }
    /* eqs. (3)-(4) generalised: control point at b from the last axle, direction alpha */
    {
        marv_real sa;
        marv_real ca;
        marv_sincos(marv_add(alpha, out->elem[p->n_trailers].psi), &sa, &ca);
        out->xc = marv_add(out->elem[p->n_trailers].x, marv_mul(p->b, ca));
        out->yc = marv_add(out->elem[p->n_trailers].y, marv_mul(p->b, sa));
    }
    return MARV_OK;
}

int marv_chain_tractor_from_control(const marv_chain_params *p, marv_real xc, marv_real yc,
                                    marv_real psi_N, const marv_real gamma[], marv_real alpha,
                                    marv_pose *tractor)
{
    int i;
    int rc;
    marv_real x;
    marv_real y;
    marv_real psi;
    if (tractor == NULL) {
        return MARV_E_NULL;
    }
    tractor->x = MARV_R(0.0);
    tractor->y = MARV_R(0.0);
    tractor->psi = MARV_R(0.0);
    if (p == NULL || gamma == NULL) {
        return MARV_E_NULL;
    }
    rc = marv_chain_validate(p);
    if (rc != MARV_OK) {
        return rc;
    }
    if (!marv_isfinite(xc) || !marv_isfinite(yc) || !marv_isfinite(psi_N) ||
        !marv_isfinite(alpha) || !gammas_finite(gamma, p->n_trailers)) {
        return MARV_E_NONFINITE;
    }
    psi = marv_wrap_angle(psi_N);
    /* inverse of eqs. (3)-(4): last axle from the control point */
    {
        marv_real sa;
        marv_real ca;
        marv_sincos(marv_add(alpha, psi), &sa, &ca);
        x = marv_sub(xc, marv_mul(p->b, ca));
        y = marv_sub(yc, marv_mul(p->b, sa));
    }
    for (i = p->n_trailers; i >= 1; --i) {
        const marv_real psi_prev = marv_wrap_angle(marv_add(psi, gamma[i])); /* eqs. (5)-(6) */
        marv_real s1;
        marv_real c1;
        marv_real s0;
        marv_real c0;
        marv_sincos(psi, &s1, &c1);
        marv_sincos(psi_prev, &s0, &c0);
        /* inverse of eqs. (1)-(2) generalised */
        x = marv_add(marv_add(x, marv_mul(p->L[i], c1)), marv_mul(p->Lh[i - 1], c0));
        y = marv_add(marv_add(y, marv_mul(p->L[i], s1)), marv_mul(p->Lh[i - 1], s0));
        psi = psi_prev;
    }
    tractor->x = x;
    tractor->y = y;
    tractor->psi = psi;
    return MARV_OK;
}

/* Common entry checks of the two transmissions; zeroes out. */
static int vel_prologue(const marv_chain_params *p, const marv_real gamma[], marv_real a,
                        marv_real b, marv_chain_vel *out, int check)
{
    int rc;
    if (out == NULL) {
        return MARV_E_NULL;
    }
    (void)memset(out, 0, sizeof(*out));
    if (p == NULL || gamma == NULL) {
        return MARV_E_NULL;
    }
    rc = (check != 0) ? marv_chain_validate(p) : MARV_OK;
    if (rc != MARV_OK) {
        return rc;
    }
    if (!marv_isfinite(a) || !marv_isfinite(b) || !gammas_finite(gamma, p->n_trailers)) {
        return MARV_E_NONFINITE;
    }
    return MARV_OK;
}

static int vel_backward_impl(const marv_chain_params *p, const marv_real gamma[], marv_real uN,
                             marv_real wN, marv_chain_vel *out, int check)
{
    int i;
    const int rc = vel_prologue(p, gamma, uN, wN, out, check);
    if (rc != MARV_OK) {
        return rc;
    }
    out->u[p->n_trailers] = uN;
    out->w[p->n_trailers] = wN;
    for (i = p->n_trailers; i >= 1; --i) {
        marv_real cg;
        marv_real sg;
        marv_real num;
        const marv_real ui = out->u[i];
        const marv_real wl = marv_mul(out->w[i], p->L[i]);
        marv_sincos(gamma[i], &sg, &cg);
        /* eqs. (8) and (10) generalised */
        out->u[i - 1] = marv_add(marv_mul(ui, cg), marv_mul(wl, sg));
        /* eqs. (9) and (11) generalised */
        num = marv_sub(marv_mul(ui, sg), marv_mul(wl, cg));
        if (!marv_isfinite(num)) {
            break; /* overflow: caught below */
        }
        out->w[i - 1] = marv_div(num, p->Lh[i - 1], MARV_R(0.0));
    }
    if (i >= 1) {
        (void)memset(out, 0, sizeof(*out));
        return MARV_E_NONFINITE;
    }
    for (i = 0; i <= p->n_trailers; ++i) {
        if (!marv_isfinite(out->u[i]) || !marv_isfinite(out->w[i])) {
            (void)memset(out, 0, sizeof(*out));
            return MARV_E_NONFINITE;
        }
    }
    return MARV_OK;
}

static int vel_forward_impl(const marv_chain_params *p, const marv_real gamma[], marv_real u0,
                            marv_real w0, marv_chain_vel *out, int check)
{
    int i;
    const int rc = vel_prologue(p, gamma, u0, w0, out, check);
    if (rc != MARV_OK) {
        return rc;
    }
    out->u[0] = u0;
    out->w[0] = w0;
    for (i = 1; i <= p->n_trailers; ++i) {
        marv_real cg;
        marv_real sg;
        marv_real num;
        const marv_real up = out->u[i - 1];
        const marv_real wl = marv_mul(out->w[i - 1], p->Lh[i - 1]);
        marv_sincos(gamma[i], &sg, &cg);
        /* inverse of eqs. (8)/(10): hitch velocity projected on the heading of trailer i */
        out->u[i] = marv_add(marv_mul(up, cg), marv_mul(wl, sg));
        /* inverse of eqs. (9)/(11): hitch velocity normal to trailer i, divided by L_i */
        num = marv_sub(marv_mul(up, sg), marv_mul(wl, cg));
        if (!marv_isfinite(num)) {
            break; /* overflow: caught below */
        }
        out->w[i] = marv_div(num, p->L[i], MARV_R(0.0));
    }
    if (i <= p->n_trailers) {
        (void)memset(out, 0, sizeof(*out));
        return MARV_E_NONFINITE;
    }
    for (i = 0; i <= p->n_trailers; ++i) {
        if (!marv_isfinite(out->u[i]) || !marv_isfinite(out->w[i])) {
            (void)memset(out, 0, sizeof(*out));
            return MARV_E_NONFINITE;
        }
    }
    return MARV_OK;
}

static int diff_to_wheels_impl(const marv_chain_params *p, marv_real u0, marv_real w0,
                               marv_real *v_left, marv_real *v_right, int check)
{
    int rc;
    marv_real half;
    if (v_left == NULL || v_right == NULL) {
        return MARV_E_NULL;
    }
    *v_left = MARV_R(0.0);
    *v_right = MARV_R(0.0);
    if (p == NULL) {
        return MARV_E_NULL;
    }
    rc = (check != 0) ? marv_chain_validate(p) : MARV_OK;
    if (rc != MARV_OK) {
        return rc;
    }
    if (!marv_isfinite(u0) || !marv_isfinite(w0)) {
        return MARV_E_NONFINITE;
    }
    half = marv_mul(marv_mul(MARV_R(0.5), p->track_m), w0);
    if (!marv_isfinite(marv_sub(u0, half)) || !marv_isfinite(marv_add(u0, half))) {
        return MARV_E_NONFINITE;
    }
    *v_left = marv_sub(u0, half);
    *v_right = marv_add(u0, half);
    return MARV_OK;
}

/* The public functions check the parameters on every call; the _trusted ones
 * (marv_chain_trusted.h) do not, for parameters validated once. Same code otherwise. */
int marv_chain_poses_from_tractor(const marv_chain_params *p, const marv_pose *tractor,
                                  const marv_real gamma[], marv_real alpha,
                                  marv_chain_poses *out)
{
    return poses_impl(p, tractor, gamma, alpha, out, 1);
}

int marv_chain_poses_from_tractor_trusted(const marv_chain_params *p, const marv_pose *tractor,
                                          const marv_real gamma[], marv_real alpha,
                                          marv_chain_poses *out)
{
    return poses_impl(p, tractor, gamma, alpha, out, 0);
}

int marv_chain_vel_backward(const marv_chain_params *p, const marv_real gamma[], marv_real uN,
                            marv_real wN, marv_chain_vel *out)
{
    return vel_backward_impl(p, gamma, uN, wN, out, 1);
}

int marv_chain_vel_backward_trusted(const marv_chain_params *p, const marv_real gamma[],
                                    marv_real uN, marv_real wN, marv_chain_vel *out)
{
    return vel_backward_impl(p, gamma, uN, wN, out, 0);
}

int marv_chain_vel_forward(const marv_chain_params *p, const marv_real gamma[], marv_real u0,
                           marv_real w0, marv_chain_vel *out)
{
    return vel_forward_impl(p, gamma, u0, w0, out, 1);
}

int marv_chain_vel_forward_trusted(const marv_chain_params *p, const marv_real gamma[],
                                   marv_real u0, marv_real w0, marv_chain_vel *out)
{
    return vel_forward_impl(p, gamma, u0, w0, out, 0);
}

int marv_chain_diff_to_wheels(const marv_chain_params *p, marv_real u0, marv_real w0,
                              marv_real *v_left, marv_real *v_right)
{
    return diff_to_wheels_impl(p, u0, w0, v_left, v_right, 1);
}

int marv_chain_diff_to_wheels_trusted(const marv_chain_params *p, marv_real u0, marv_real w0,
                                      marv_real *v_left, marv_real *v_right)
{
    return diff_to_wheels_impl(p, u0, w0, v_left, v_right, 0);
}

int marv_chain_diff_from_wheels(const marv_chain_params *p, marv_real v_left, marv_real v_right,
                                marv_real *u0, marv_real *w0)
{
    int rc;
    marv_real u;
    marv_real w;
    if (u0 == NULL || w0 == NULL) {
        return MARV_E_NULL;
    }
    *u0 = MARV_R(0.0);
    *w0 = MARV_R(0.0);
    if (p == NULL) {
        return MARV_E_NULL;
    }
    rc = marv_chain_validate(p);
    if (rc != MARV_OK) {
        return rc;
    }
    if (!marv_isfinite(v_left) || !marv_isfinite(v_right)) {
        return MARV_E_NONFINITE;
    }
    u = marv_add(marv_mul(MARV_R(0.5), v_right), marv_mul(MARV_R(0.5), v_left));
    w = marv_sub(v_right, v_left);
    if (!marv_isfinite(w)) {
        return MARV_E_NONFINITE;
    }
    w = marv_div(w, p->track_m, MARV_R(0.0));
    if (!marv_isfinite(u) || !marv_isfinite(w)) {
        return MARV_E_NONFINITE;
    }
    *u0 = u;
    *w0 = w;
    return MARV_OK;
}
