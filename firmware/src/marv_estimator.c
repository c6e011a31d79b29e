/**
 * @file marv_estimator.c
 * @brief Odometry / hitch-encoder estimator (see marv_estimator.h for the contract).
 */
#include "marv/marv_estimator.h"

#include <stddef.h>
#include <string.h>

#include "marv/marv_math.h"

/* Largest hitch resolution: counts stay exact in a float and in an int32. */
#define HITCH_RES_MAX 16777216u

#if MARV_FIXED
/* n * x / d (d > 0), rounded to nearest and saturated, as one exact integer ratio: without the
 * intermediate rounding and saturation of marv_mul/marv_div, and for any n and d (marv_from_int
 * saturates beyond 32767). |n * x.q| <= 2^62: no int64 overflow. */
static marv_real mul_ratio(int32_t n, marv_real x, uint32_t d)
{
    const int64_t num = (int64_t)n * (int64_t)x.q;
    const uint64_t mag = (uint64_t)((num >= 0) ? num : -num); /* < 2^62 */
    uint32_t rem;
    const int64_t q = (int64_t)marv_q16_udivmod(mag + (uint64_t)(d / 2u), d, &rem);
    (void)rem;
    return marv_rq(marv_q16_sat((num >= 0) ? q : -q));
}

/* The scalar floor((num + *carry) / den) (den > 0, |num| < 2^62); *carry, in [0, den), takes
 * the remainder to the next call: the results of a sequence of calls sum to the exact ratio of
 * the summed numerators, rounded to nearest when *carry started at den / 2. */
static marv_real ratio_carry(int64_t num, uint32_t den, uint32_t *carry)
{
    const int64_t n = num + (int64_t)*carry;
    uint32_t r;
    int64_t q;
    if (n >= 0) {
        q = (int64_t)marv_q16_udivmod((uint64_t)n, den, &r);
    } else {
        /* floor of a negative quotient: -(ceil(|n| / den)), remainder den - (|n| mod den) */
        q = -(int64_t)marv_q16_udivmod((uint64_t)(-n), den, &r);
        if (r != 0u) {
            q -= 1;
            r = den - r;
        }
    }
    *carry = r;
    return marv_rq(marv_q16_sat(q));
}
#endif

/* sin(h)/h, with its series near 0. */
static marv_real sinc(marv_real h)
{
#if MARV_FIXED
    /* sin(h)/h in Q16.16 is 0.5 LSB / |h| off (0.8 % at h = 1e-3): the series
     * 1 - h^2/6 + h^4/120 up to |h| = 0.5 (truncation h^6/5040 <= 3.1e-6, 0.2 LSB) */
    if (marv_lt(marv_fabs(h), MARV_R(0.5))) {
        const marv_real h2 = marv_mul(h, h);
        return marv_sub(MARV_R(1.0),
                        marv_mul(h2, marv_sub(MARV_R(0.16666666666666667),
                                              marv_mul(h2, MARV_R(0.00833333333333333)))));
    }
#else
    if (marv_lt(marv_fabs(h), MARV_R(1e-3))) {
        return marv_sub(MARV_R(1.0), marv_quot(marv_mul(h, h), MARV_R(6.0)));
    }
#endif
    return marv_div(marv_sin(h), h, MARV_R(1.0));
}

static uint32_t counter_mask(uint32_t bits)
{
    return (bits >= 32u) ? UINT32_MAX : (((uint32_t)1u << bits) - 1u);
}

void marv_estimator_default_params(marv_estimator_params *p)
{
    uint32_t k;
    if (p == NULL) {
        return;
    }
    (void)memset(p, 0, sizeof(*p));
    p->wheel_radius_m = MARV_R(0.0975);
    p->track_width_m = MARV_R(0.33);
    p->ticks_per_rev = 76600u; /* 500 lines x 4 (quadrature) x 38.3 (gearbox) */
    p->counter_bits = 32u;
    p->max_tick_step = 25000u;
    p->n_hitches = 2u;
    p->hitch_resolution = 4096u; /* 12-bit absolute encoder */
    for (k = 0u; k < (uint32_t)MARV_MAX_TRAILERS; ++k) {
        p->hitch_zero[k] = 0u;
        p->hitch_sign[k] = 1;
    }
}

int marv_estimator_check_params(const marv_estimator_params *p)
{
    uint32_t k;
    if (p == NULL) {
        return MARV_E_NULL;
    }
    if (!marv_isfinite(p->wheel_radius_m) || !marv_gt(p->wheel_radius_m, MARV_R(0.0))) {
        return MARV_EST_E_WHEEL_RADIUS;
    }
    if (!marv_isfinite(p->track_width_m) || !marv_gt(p->track_width_m, MARV_R(0.0))) {
        return MARV_EST_E_TRACK_WIDTH;
    }
    if (p->ticks_per_rev == 0u || p->ticks_per_rev > (uint32_t)INT32_MAX) {
        return MARV_EST_E_TICKS_PER_REV;
    }
    if (p->counter_bits < 8u || p->counter_bits > 32u) {
        return MARV_EST_E_COUNTER_BITS;
    }
    if (p->max_tick_step == 0u || p->max_tick_step >= (1u << (p->counter_bits - 1u))) {
        return MARV_EST_E_MAX_TICK_STEP;
    }
    if (p->n_hitches < 1u || p->n_hitches > (uint32_t)MARV_MAX_TRAILERS) {
        return MARV_EST_E_N_HITCHES;
    }
    if (p->hitch_resolution < 2u || p->hitch_resolution > HITCH_RES_MAX) {
        return MARV_EST_E_HITCH_RES;
    }
    for (k = 0u; k < p->n_hitches; ++k) {
        if (p->hitch_zero[k] >= p->hitch_resolution) {
            return MARV_EST_E_HITCH_ZERO;
        }
    }
    for (k = 0u; k < p->n_hitches; ++k) {
        if (p->hitch_sign[k] != 1 && p->hitch_sign[k] != -1) {
            return MARV_EST_E_HITCH_SIGN;
        }
    }
    return MARV_OK;
}

/* Hitch angle without checks (count < resolution, k < n_hitches). */
static marv_real hitch_angle(const marv_estimator_params *p, uint32_t k, uint32_t count)
{
    const int32_t diff = (int32_t)count - (int32_t)p->hitch_zero[k];
    const int32_t signed_diff = (p->hitch_sign[k] < 0) ? -diff : diff;
#if MARV_FIXED
    /* 2 pi / resolution (1.5e-3 rad = 100 LSB at 4096 counts) is up to 0.5 % off as Q16.16:
     * signed_diff * 2 pi / resolution in one exact ratio (|signed_diff| < resolution <= 2^24) */
    return marv_wrap_angle(mul_ratio(signed_diff, MARV_TWO_PI, p->hitch_resolution));
#else
    /* resolution in 2..2^24: exact as int32 and float, a divisor >= 2 */
    const marv_real per_count = marv_quot(MARV_TWO_PI, marv_from_int((int32_t)p->hitch_resolution));
    return marv_wrap_angle(marv_mul(marv_from_int(signed_diff), per_count));
#endif
}

static int counts_check(const marv_estimator_params *p, const uint32_t *counts)
{
    uint32_t k;
    for (k = 0u; k < p->n_hitches; ++k) {
        if (counts[k] >= p->hitch_resolution) {
            return MARV_E_RANGE;
        }
    }
    return MARV_OK;
}

static int gammas_check(const marv_estimator_params *p, const marv_real *gamma)
{
    uint32_t k;
    for (k = 0u; k < p->n_hitches; ++k) {
        if (!marv_isfinite(gamma[k])) {
            return MARV_E_NONFINITE;
        }
    }
    return MARV_OK;
}

/* psi_i = wrap(psi_{i-1} - gamma_i) from the (already set) gamma[1..N] and psi[0]. */
static void chain_headings(marv_est_state *st)
{
    uint32_t i;
    for (i = 1u; i <= st->n; ++i) {
        st->psi[i] = marv_wrap_angle(marv_sub(st->psi[i - 1u], st->gamma[i]));
    }
}

/* Signed increment of a counter modulo 2^bits (masked inputs). */
static int64_t tick_delta(uint32_t now, uint32_t prev, uint32_t mask)
{
    const uint32_t d = (now - prev) & mask;
    const uint32_t half = (mask >> 1) + 1u; /* 2^(bits-1) */
    if (d >= half) {
        return (int64_t)d - (int64_t)mask - 1; /* d - 2^bits */
    }
    return (int64_t)d;
}

static int64_t abs64(int64_t v) { return (v < 0) ? -v : v; }

static int common_init(marv_estimator *est, const marv_estimator_params *prm, marv_real x,
                       marv_real y, marv_real psi0)
{
    int rc;
    if (est == NULL || prm == NULL) {
        return MARV_E_NULL;
    }
    est->initialised = 0;
    rc = marv_estimator_check_params(prm);
    if (rc != MARV_OK) {
        return rc;
    }
    if (!marv_isfinite(x) || !marv_isfinite(y) || !marv_isfinite(psi0)) {
        return MARV_E_NONFINITE;
    }
    return MARV_OK;
}

/* Everything but the hitch angles and the tick reference. */
static void common_set(marv_estimator *est, const marv_estimator_params *prm, uint32_t now_ms,
                       marv_real x, marv_real y, marv_real psi0)
{
    uint32_t i;
    (void)memset(est, 0, sizeof(*est));
    est->prm = *prm;
    est->mask = counter_mask(prm->counter_bits);
#if MARV_FIXED
    est->circ_m = marv_mul(MARV_TWO_PI, prm->wheel_radius_m); /* see marv_estimator_update() */
    est->carry[0] = prm->ticks_per_rev / 2u;
    est->carry[1] = prm->ticks_per_rev / 2u;
    est->carry[2] = (uint32_t)prm->track_width_m.q / 2u; /* track_width_m > 0 (checked) */
    est->carry[3] = (uint32_t)MARV_Q16_ONE; /* half of the position steps' divisor 2^17 */
    est->carry[4] = (uint32_t)MARV_Q16_ONE;
#else
    /* ticks_per_rev in 1..2^31-1 (checked): a divisor >= 1 */
    est->m_per_tick = marv_quot(marv_mul(MARV_TWO_PI, prm->wheel_radius_m),
                                marv_from_int((int32_t)prm->ticks_per_rev));
#endif
    est->st.n = prm->n_hitches;
    est->st.x = x;
    est->st.y = y;
    est->st.psi[0] = marv_wrap_angle(psi0);
    est->st.stamp_ms = now_ms;
    est->rate_ms = now_ms;
    for (i = 0u; i <= (uint32_t)MARV_MAX_TRAILERS; ++i) {
        est->st.gamma[i] = MARV_R(0.0);
        est->st.psi_dot[i] = MARV_R(0.0);
    }
}

static void finish_init(marv_estimator *est)
{
    uint32_t i;
    chain_headings(&est->st);
    for (i = 0u; i <= est->st.n; ++i) {
        est->psi_ref[i] = est->st.psi[i];
    }
    est->initialised = 1;
}

MARV_COLD int marv_estimator_init(marv_estimator *est, const marv_estimator_params *prm, uint32_t now_ms,
                        marv_real x0_m, marv_real y0_m, marv_real psi0_rad,
                        uint32_t left_ticks, uint32_t right_ticks,
                        const uint32_t *hitch_counts)
{
    int rc = common_init(est, prm, x0_m, y0_m, psi0_rad);
    if (rc != MARV_OK) {
        return rc;
    }
    if (hitch_counts != NULL) {
        rc = counts_check(prm, hitch_counts);
        if (rc != MARV_OK) {
            return rc;
        }
    }
    common_set(est, prm, now_ms, x0_m, y0_m, psi0_rad);
    est->left = left_ticks & est->mask;
    est->right = right_ticks & est->mask;
    if (hitch_counts != NULL) {
        uint32_t k;
        for (k = 0u; k < prm->n_hitches; ++k) {
            est->st.gamma[k + 1u] = hitch_angle(prm, k, hitch_counts[k]);
        }
    }
    finish_init(est);
    return MARV_OK;
}

int marv_estimator_init_ideal(marv_estimator *est, const marv_estimator_params *prm,
                              uint32_t now_ms, marv_real x_m, marv_real y_m, marv_real psi0_rad,
                              const marv_real *gamma_rad)
{
    int rc = common_init(est, prm, x_m, y_m, psi0_rad);
    if (rc != MARV_OK) {
        return rc;
    }
    if (gamma_rad != NULL) {
        rc = gammas_check(prm, gamma_rad);
        if (rc != MARV_OK) {
            return rc;
        }
    }
    common_set(est, prm, now_ms, x_m, y_m, psi0_rad);
    if (gamma_rad != NULL) {
        uint32_t k;
        for (k = 0u; k < prm->n_hitches; ++k) {
            est->st.gamma[k + 1u] = marv_wrap_angle(gamma_rad[k]);
        }
    }
    finish_init(est);
    return MARV_OK;
}

/* 1 when now_ms lies before the last accepted update (difference >= 2^31 ms). */
static int time_backwards(const marv_estimator *est, uint32_t now_ms)
{
    return (((now_ms - est->st.stamp_ms) & 0x80000000u) != 0u) ? 1 : 0;
}

/* v / dt, dt = dt_ms milliseconds (0 < dt_ms < 2^31: time_backwards()), or `fallback`. */
static marv_real per_dt(marv_real v, uint32_t dt_ms, marv_real fallback)
{
#if MARV_FIXED
    /* 1 ms is 65.5 LSB (dt_ms * 1e-3 would be up to 0.7 % off) and dt_ms may exceed 32767:
     * v * 1000 / dt_ms in one exact ratio, the time kept as an integer */
    (void)fallback;
    return mul_ratio(1000, v, dt_ms);
#else
    return marv_div(v, marv_mul(marv_from_int((int32_t)dt_ms), MARV_R(1e-3)), fallback);
#endif
}

/* Accumulate the step (ds, dpsi) and compute the rates when time has advanced. The pose,
 * psi[0] and the gammas must already be set; computes the trailer headings. */
static void step_rates(marv_estimator *est, uint32_t now_ms, marv_real ds, marv_real dpsi)
{
    const uint32_t dt_ms = now_ms - est->rate_ms;
    marv_est_state *st = &est->st;
    chain_headings(st);
    est->pend_ds = marv_add(est->pend_ds, ds);
    est->pend_dpsi = marv_add(est->pend_dpsi, dpsi);
    if (dt_ms > 0u) {
        uint32_t i;
        st->u0 = per_dt(est->pend_ds, dt_ms, st->u0);
        st->omega0 = per_dt(est->pend_dpsi, dt_ms, st->omega0);
        st->psi_dot[0] = st->omega0;
        for (i = 1u; i <= st->n; ++i) {
            st->psi_dot[i] = per_dt(marv_wrap_angle(marv_sub(st->psi[i], est->psi_ref[i])),
                                    dt_ms, st->psi_dot[i]);
        }
        for (i = 0u; i <= st->n; ++i) {
            est->psi_ref[i] = st->psi[i];
        }
        est->pend_ds = MARV_R(0.0);
        est->pend_dpsi = MARV_R(0.0);
        est->rate_ms = now_ms;
    }
    st->stamp_ms = now_ms;
    if (st->updates < UINT32_MAX) {
        ++st->updates;
    }
}

int marv_estimator_update(marv_estimator *est, uint32_t now_ms, uint32_t left_ticks,
                          uint32_t right_ticks, const uint32_t *hitch_counts)
{
    uint32_t right_m = right_ticks;
    uint32_t left_m = left_ticks;
    uint32_t k;
    int64_t dl;
    int64_t dr;
    int rc;
    marv_real sl;
    marv_real sr;
    marv_real ds;
    marv_real dpsi;
    marv_real chord;
    marv_real mid;
    marv_est_state *st;
    if (est == NULL || hitch_counts == NULL) {
        return MARV_E_NULL;
    }
    if (!est->initialised) {
        return MARV_EST_E_NOT_INIT;
    }
    if (time_backwards(est, now_ms) != 0) {
        return MARV_EST_E_TIME;
    }
    rc = counts_check(&est->prm, hitch_counts);
    if (rc != MARV_OK) {
        return rc;
    }
    left_m &= est->mask;
    right_m &= est->mask;
    dl = tick_delta(left_m, est->left, est->mask);
    dr = tick_delta(right_m, est->right, est->mask);
    if (abs64(dl) > (int64_t)est->prm.max_tick_step ||
        abs64(dr) > (int64_t)est->prm.max_tick_step) {
        return MARV_EST_E_TICK_JUMP;
    }
    /* |dl|, |dr| <= max_tick_step < 2^31: exact as int32, and as float below 2^24. */
    st = &est->st;
#if MARV_FIXED
    /* The travel per tick (8.0e-6 m by default) is below 1 LSB: ticks * circumference /
     * ticks_per_rev, the turn (sr - sl) / track_width and the position steps, each as one
     * exact ratio whose remainder is carried to the next update, so that their sums stay
     * exact within 1 LSB: rounded at each update, a steady motion drifts by up to 0.5 LSB per
     * wheel, 3.5 LSB = 5e-5 rad of heading and 1.5 LSB of position per update. */
    sl = ratio_carry(dl * (int64_t)est->circ_m.q, est->prm.ticks_per_rev, &est->carry[0]);
    sr = ratio_carry(dr * (int64_t)est->circ_m.q, est->prm.ticks_per_rev, &est->carry[1]);
    dpsi = ratio_carry((int64_t)marv_sub(sr, sl).q * (int64_t)MARV_Q16_ONE,
                       (uint32_t)est->prm.track_width_m.q, &est->carry[2]);
    ds = marv_mul(MARV_R(0.5), marv_add(sr, sl));
    chord = marv_mul(marv_add(sr, sl), sinc(marv_mul(MARV_R(0.5), dpsi))); /* twice the chord */
#else
    sl = marv_mul(marv_from_int((int32_t)dl), est->m_per_tick);
    sr = marv_mul(marv_from_int((int32_t)dr), est->m_per_tick);
    dpsi = marv_div(marv_sub(sr, sl), est->prm.track_width_m, MARV_R(0.0));
    ds = marv_mul(MARV_R(0.5), marv_add(sr, sl));
    chord = marv_mul(ds, sinc(marv_mul(MARV_R(0.5), dpsi)));
#endif
    mid = marv_add(st->psi[0], marv_mul(MARV_R(0.5), dpsi));
    {
        marv_real sm;
        marv_real cm;
        marv_sincos(mid, &sm, &cm);
#if MARV_FIXED
        /* (2 chord) cos(mid) / 2 and (2 chord) sin(mid) / 2, remainders carried (above) */
        st->x = marv_add(st->x, ratio_carry((int64_t)chord.q * (int64_t)cm.q,
                                            2u * (uint32_t)MARV_Q16_ONE, &est->carry[3]));
        st->y = marv_add(st->y, ratio_carry((int64_t)chord.q * (int64_t)sm.q,
                                            2u * (uint32_t)MARV_Q16_ONE, &est->carry[4]));
#else
        st->x = marv_add(st->x, marv_mul(chord, cm));
        st->y = marv_add(st->y, marv_mul(chord, sm));
#endif
    }
    st->psi[0] = marv_wrap_angle(marv_add(st->psi[0], dpsi));
    for (k = 0u; k < st->n; ++k) {
        st->gamma[k + 1u] = hitch_angle(&est->prm, k, hitch_counts[k]);
    }
    est->left = left_m;
    est->right = right_m;
    step_rates(est, now_ms, ds, dpsi);
    return MARV_OK;
}

int marv_estimator_resync_ticks(marv_estimator *est, uint32_t left_ticks, uint32_t right_ticks)
{
    if (est == NULL) {
        return MARV_E_NULL;
    }
    if (!est->initialised) {
        return MARV_EST_E_NOT_INIT;
    }
    est->left = left_ticks & est->mask;
    est->right = right_ticks & est->mask;
    return MARV_OK;
}

int marv_estimator_set_ideal(marv_estimator *est, uint32_t now_ms, marv_real x_m, marv_real y_m,
                             marv_real psi0_rad, const marv_real *gamma_rad)
{
    uint32_t k;
    int rc;
    marv_real dpsi;
    marv_real mid;
    marv_real proj;
    marv_real ds;
    marv_est_state *st;
    if (est == NULL || gamma_rad == NULL) {
        return MARV_E_NULL;
    }
    if (!est->initialised) {
        return MARV_EST_E_NOT_INIT;
    }
    if (time_backwards(est, now_ms) != 0) {
        return MARV_EST_E_TIME;
    }
    if (!marv_isfinite(x_m) || !marv_isfinite(y_m) || !marv_isfinite(psi0_rad)) {
        return MARV_E_NONFINITE;
    }
    rc = gammas_check(&est->prm, gamma_rad);
    if (rc != MARV_OK) {
        return rc;
    }
    st = &est->st;
    /* Invert the arc step: chord along the mid heading = ds sinc(dpsi/2). */
    dpsi = marv_wrap_angle(marv_sub(psi0_rad, st->psi[0]));
    mid = marv_add(st->psi[0], marv_mul(MARV_R(0.5), dpsi));
    {
        marv_real sm;
        marv_real cm;
        marv_sincos(mid, &sm, &cm);
        proj = marv_add(marv_mul(marv_sub(x_m, st->x), cm), marv_mul(marv_sub(y_m, st->y), sm));
    }
    ds = marv_div(proj, sinc(marv_mul(MARV_R(0.5), dpsi)), proj);
    st->x = x_m;
    st->y = y_m;
    st->psi[0] = marv_wrap_angle(psi0_rad);
    for (k = 0u; k < st->n; ++k) {
        st->gamma[k + 1u] = marv_wrap_angle(gamma_rad[k]);
    }
    step_rates(est, now_ms, ds, dpsi);
    return MARV_OK;
}

const marv_est_state *marv_estimator_state(const marv_estimator *est)
{
    if (est == NULL || !est->initialised) {
        return NULL;
    }
    return &est->st;
}

int marv_estimator_hitch_angle(const marv_estimator *est, uint32_t k, uint32_t count,
                               marv_real *gamma_rad)
{
    if (est == NULL || gamma_rad == NULL) {
        return MARV_E_NULL;
    }
    if (!est->initialised) {
        return MARV_EST_E_NOT_INIT;
    }
    if (k >= est->prm.n_hitches || count >= est->prm.hitch_resolution) {
        return MARV_E_RANGE;
    }
    *gamma_rad = hitch_angle(&est->prm, k, count);
    return MARV_OK;
}
