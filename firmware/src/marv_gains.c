/**
 * @file marv_gains.c
 * @brief Online gain adjustment, eqs. (26)-(28) (see marv_gains.h).
 */
#include "marv/marv_gains.h"

#include <string.h>

#include "marv/marv_math.h"

static int gains_positive(marv_real v)
{
    return (marv_isfinite(v) && marv_gt(v, MARV_R(0.0))) ? 1 : 0;
}

static int non_negative(marv_real v)
{
    return (marv_isfinite(v) && marv_ge(v, MARV_R(0.0))) ? 1 : 0;
}

int marv_gains_default_params(marv_gains_params *p, int n_trailers)
{
    int nt = n_trailers;
    int i;
    int rc = MARV_OK;
    if (p == NULL) {
        return MARV_E_NULL;
    }
    if (nt < 1 || nt > MARV_MAX_TRAILERS) {
        nt = 2;
        rc = MARV_GAINS_E_N;
    }
    (void)memset(p, 0, sizeof(*p));
    p->method = MARV_GAINS_PAPER;
    p->unit = MARV_GAINS_UNIT_DEG;
    p->sign = MARV_GAINS_SIGN_ABS;
    p->update = MARV_GAINS_UPDATE_NOMINAL;
    p->K1 = MARV_R(0.8);
    p->K2 = MARV_R(0.8);
    p->ku = MARV_R(4.0);
    p->kw = MARV_R(4.0);
    p->lambda_K1 = MARV_R(0.015);
    p->lambda_ku = MARV_R(0.2);
    p->lambda_kw = MARV_R(0.1);
    p->w0ref_threshold = marv_mul(MARV_R(20.0), MARV_DEG2RAD);
    p->n_trailers = nt;
    for (i = 0; i < nt; ++i) {
        p->psi_dot_threshold[i] = marv_mul(MARV_R(20.0), MARV_DEG2RAD);
    }
    p->psi_dot_threshold[nt] = marv_mul(MARV_R(10.0), MARV_DEG2RAD);
    p->gain_floor = MARV_R(0.01);
    return rc;
}

MARV_COLD int marv_gains_validate(const marv_gains_params *p)
{
    int i;
    if (p == NULL) {
        return MARV_E_NULL;
    }
    if ((int)p->method != (int)MARV_GAINS_FIXED && (int)p->method != (int)MARV_GAINS_PAPER) {
        return MARV_GAINS_E_METHOD;
    }
    if ((int)p->unit != (int)MARV_GAINS_UNIT_DEG && (int)p->unit != (int)MARV_GAINS_UNIT_RAD) {
        return MARV_GAINS_E_UNIT;
    }
    if ((int)p->sign != (int)MARV_GAINS_SIGN_ABS &&
        (int)p->sign != (int)MARV_GAINS_SIGN_POSITIVE) {
        return MARV_GAINS_E_SIGN;
    }
    if ((int)p->update != (int)MARV_GAINS_UPDATE_NOMINAL &&
        (int)p->update != (int)MARV_GAINS_UPDATE_COMPOUND) {
        return MARV_GAINS_E_UPDATE;
    }
    if (!gains_positive(p->K1)) {
        return MARV_GAINS_E_K1;
    }
    if (!gains_positive(p->K2)) {
        return MARV_GAINS_E_K2;
    }
    if (!gains_positive(p->ku)) {
        return MARV_GAINS_E_KU;
    }
    if (!gains_positive(p->kw)) {
        return MARV_GAINS_E_KW;
    }
    if (!non_negative(p->lambda_K1)) {
        return MARV_GAINS_E_LAMBDA_K1;
    }
    if (!non_negative(p->lambda_ku)) {
        return MARV_GAINS_E_LAMBDA_KU;
    }
    if (!non_negative(p->lambda_kw)) {
        return MARV_GAINS_E_LAMBDA_KW;
    }
    if (!non_negative(p->w0ref_threshold)) {
        return MARV_GAINS_E_W0REF_THR;
    }
    if (p->n_trailers < 1 || p->n_trailers > MARV_MAX_TRAILERS) {
        return MARV_GAINS_E_N;
    }
    for (i = 0; i <= p->n_trailers; ++i) {
        if (!non_negative(p->psi_dot_threshold[i])) {
            return MARV_GAINS_E_PSIDOT_THR(i);
        }
    }
    if (!gains_positive(p->gain_floor) || marv_gt(p->gain_floor, MARV_R(1.0))) {
        return MARV_GAINS_E_FLOOR;
    }
    return MARV_OK;
}

static void set_nominal(marv_gains *g)
{
    g->g.K1 = g->p.K1;
    g->g.K2 = g->p.K2;
    g->g.ku = g->p.ku;
    g->g.kw = g->p.kw;
    g->active = 0;
}

int marv_gains_init(marv_gains *g, const marv_gains_params *p)
{
    int rc;
    if (g == NULL) {
        return MARV_E_NULL;
    }
    (void)memset(g, 0, sizeof(*g));
    rc = marv_gains_validate(p);
    if (rc != MARV_OK) {
        return rc;
    }
    g->p = *p;
    set_nominal(g);
    g->ready = 1;
    return MARV_OK;
}

void marv_gains_reset(marv_gains *g)
{
    if (g == NULL || g->ready != 1) {
        return;
    }
    set_nominal(g);
}

marv_real marv_gains_divisor(const marv_gains_params *p, marv_real lambda, marv_real w0ref)
{
    marv_real w;
    marv_real den;
    if (p == NULL || !marv_isfinite(lambda) || !marv_isfinite(w0ref)) {
        return MARV_R(1.0);
    }
    /* reading (b): sign */
    /* cppcheck-suppress nullPointerRedundantCheck ; p == NULL returned above: in the fixed-point configuration marv_isfinite is the constant 1, and cppcheck then misreads the || chain of the guard */
    w = (p->sign == MARV_GAINS_SIGN_POSITIVE) ? marv_max(MARV_R(0.0), w0ref) : marv_fabs(w0ref);
    /* reading (a): unit */
    if (p->unit == MARV_GAINS_UNIT_DEG) {
        w = marv_mul(w, MARV_RAD2DEG);
    }
    den = marv_add(MARV_R(1.0), marv_mul(lambda, w)); /* denominator of eqs. (26)-(28) */
    /* clamp >= 1 (NaN from 0 * inf included); +inf stays and meets the floor in adjust()
     * (fixed point: w saturates at 32768 deg/s, |w0ref| > 572 rad/s, far beyond any drive) */
    return marv_ge(den, MARV_R(1.0)) ? den : MARV_R(1.0);
}

/* Divide one gain according to reading (c). */
static marv_real adjust(const marv_gains_params *p, marv_real nominal, marv_real previous,
                        marv_real den)
{
    const marv_real base = (p->update == MARV_GAINS_UPDATE_COMPOUND) ? previous : nominal;
    const marv_real k = marv_div(base, den, base);
    return marv_max(k, marv_mul(p->gain_floor, nominal)); /* never 0, in every mode */
}

int marv_gains_update(marv_gains *g, marv_real w0ref, const marv_real psi_dot[],
                      marv_gain_set *out)
{
    int i;
    int cond;
    if (g == NULL || psi_dot == NULL) {
        if (out != NULL) {
            (void)memset(out, 0, sizeof(*out));
            if (g != NULL && g->ready == 1) {
                *out = g->g;
            }
        }
        return MARV_E_NULL;
    }
    if (g->ready != 1) {
        if (out != NULL) {
            (void)memset(out, 0, sizeof(*out));
        }
        return MARV_GAINS_E_NOT_INIT;
    }
    cond = 0;
    if (!marv_isfinite(w0ref)) {
        cond = -1;
    }
    for (i = 0; i <= g->p.n_trailers && cond >= 0; ++i) {
        if (!marv_isfinite(psi_dot[i])) {
            cond = -1;
        }
    }
    if (cond < 0) {
        if (out != NULL) {
            *out = g->g;
        }
        return MARV_E_NONFINITE;
    }

    /* activation condition (paper sec. 3.3), generalised to elements 0..N */
    /* cppcheck-suppress misra-c2012-10.6 ; the operands are the int constants 1 and 0 (cppcheck types them signed char); the int cond gets exactly 1 or 0 */
    cond = marv_gt(marv_fabs(w0ref), g->p.w0ref_threshold) ? 1 : 0;
    for (i = 0; i <= g->p.n_trailers; ++i) {
        if (marv_gt(marv_fabs(psi_dot[i]), g->p.psi_dot_threshold[i])) {
            cond = 1;
        }
    }

    if (g->p.method == MARV_GAINS_FIXED || !cond) {
        set_nominal(g);
    } else {
        const marv_real dK1 = marv_gains_divisor(&g->p, g->p.lambda_K1, w0ref);
        const marv_real dku = marv_gains_divisor(&g->p, g->p.lambda_ku, w0ref);
        const marv_real dkw = marv_gains_divisor(&g->p, g->p.lambda_kw, w0ref);
        g->g.K1 = adjust(&g->p, g->p.K1, g->g.K1, dK1); /* eq. (26) */
        g->g.ku = adjust(&g->p, g->p.ku, g->g.ku, dku); /* eq. (27) */
        g->g.kw = adjust(&g->p, g->p.kw, g->g.kw, dkw); /* eq. (28) */
        g->g.K2 = g->p.K2;                              /* K2 is never adjusted */
        g->active = 1;
    }
    if (out != NULL) {
        *out = g->g;
    }
    return MARV_OK;
}
