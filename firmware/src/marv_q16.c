/* Q16.16 fixed-point arithmetic and math shim. See marv_q16.h.
 *
 * Internally the functions work in Q30 (value * 2^30) in int64_t, so that a Q30 product of two
 * values below 4 in magnitude stays below 2^62. Series (sin, cos, atan, exp) are evaluated by
 * Horner's rule on arguments reduced to where their truncation error is below 1e-7. */
#include "marv/marv_q16.h"

#include <stddef.h>

#define Q30_ONE ((int64_t)1073741824)     /* 2^30 */
#define Q30_HALF_PI ((int64_t)1686629713) /* pi/2 * 2^30, rounded */
#define Q30_PI ((int64_t)3373259426)      /* pi * 2^30 */
#define Q30_QUARTER_PI ((int64_t)843314857)
#define Q30_TAN_PI_8 ((int64_t)444753840) /* tan(pi/8) = sqrt(2) - 1 */
#define Q30_LOG2E ((int64_t)1549082005)   /* log2(e) */
#define Q30_LN2 ((int64_t)744261118)      /* ln 2 */
#define Q32_TWO_PI ((int64_t)26986075409) /* 2 pi * 2^32: the reduction's constant */
#define Q32_INV_TWO_PI ((int64_t)683565276) /* 2^32 / (2 pi), rounded */
#define Q16_TANH_ONE ((int64_t)589824)    /* 9.0: tanh(9) = 1 - 3.0e-8, below half an LSB */

/* n / d rounded to nearest, ties away from zero; d > 0 (0 for d <= 0, which no caller
 * passes), |n| < 2^62. */
static int64_t div_round(int64_t n, int64_t d)
{
    int64_t q;
    if (d <= 0) {
        q = 0;
    } else if (n >= 0) {
        q = (n + (d / 2)) / d;
    } else {
        q = -((-n + (d / 2)) / d);
    }
    return q;
}

/* v / 2^k rounded to nearest, ties away from zero (the same as div_round(v, 2^k)), by shifts
 * of non-negative values only; 1 <= k <= 62, |v| < 2^62. */
static int64_t shr_round(int64_t v, uint32_t k)
{
    const uint32_t sh = k - 1u;
    const uint64_t h = (uint64_t)1u << sh;
    const uint64_t m = (v >= 0) ? (uint64_t)v : (uint64_t)(-v);
    const uint64_t mq = (m + h) >> k;
    const int64_t q = (int64_t)mq;
    return (v >= 0) ? q : -q;
}

/* a * b in Q30, rounded; |a|, |b| < 2^32 (u^2 of sin/cos reaches 2.47 in Q30, beyond 2^31). */
static int64_t mul30(int64_t a, int64_t b)
{
    return shr_round(a * b, 30u);
}

/* 1/d in Q30, rounded: the series' divisions by small integers become products (their
 * relative error, below 2^-23 for d <= 182, is below 1e-9 of each term). */
#define RQ30(d) ((Q30_ONE + ((int64_t)(d) / 2)) / (int64_t)(d))

/* x / d for the series' small integers d, as a product with the rounded reciprocal */
static int64_t div_small(int64_t x, int64_t rq)
{
    return mul30(x, rq);
}

/* Q30 to Q16, rounded. */
static marv_q16 q30_to_q16(int64_t v)
{
    return marv_q16_sat(shr_round(v, 14u));
}

marv_q16 marv_q16_div(marv_q16 a, marv_q16 b, marv_q16 fallback)
{
    const int64_t n = (int64_t)a * (int64_t)MARV_Q16_ONE;
    const int64_t d = (int64_t)b;
    int64_t q;
    if (b == 0) {
        return fallback;
    }
    {
        /* |n| / |d| rounded; in 32 bits when it fits (|a| < 2^15: the common case), one
         * 64-bit division otherwise */
        const uint64_t un = (uint64_t)((n >= 0) ? n : -n);
        const uint64_t ud = (uint64_t)((d >= 0) ? d : -d);
        const uint64_t num = un + (ud / 2u);
        uint64_t uq;
        if (num <= 0xFFFFFFFFu) {
            const uint32_t n32 = (uint32_t)num;
            const uint32_t d32 = (uint32_t)ud;
            const uint32_t q32 = n32 / d32;
            uq = (uint64_t)q32;
        } else {
            uq = num / ud;
        }
        q = (int64_t)uq; /* <= 2^47 */
        if ((n < 0) != (d < 0)) {
            q = -q;
        }
    }
    return marv_q16_sat(q);
}

marv_q16 marv_q16_sqrt(marv_q16 a)
{
    uint64_t op;
    uint64_t res = 0u;
    uint64_t bit = (uint64_t)1u << 62u;
    if (a <= 0) {
        return 0;
    }
    op = (uint64_t)(uint32_t)a << 16u; /* a * 2^16: sqrt of it is sqrt(a/2^16) * 2^16 */
    while (bit > op) {
        bit >>= 2u;
    }
    while (bit != 0u) {
        if (op >= (res + bit)) {
            op -= res + bit;
            res = (res >> 1u) + bit;
        } else {
            res >>= 1u;
        }
        bit >>= 2u;
    }
    if (op > res) { /* v - res^2 > res: v is nearer (res + 1)^2 than res^2 */
        res += 1u;
    }
    return (marv_q16)res; /* <= sqrt(2^47) < 2^24 */
}

/* sin u and cos u for |u| <= pi/2 (Q30), Taylor series to u^13 / u^14. */
static void sincos_q30(int64_t u, int64_t *s, int64_t *c)
{
    const int64_t u2 = mul30(u, u);
    int64_t t = Q30_ONE - div_small(u2, RQ30(156));
    t = Q30_ONE - div_small(mul30(u2, t), RQ30(110));
    t = Q30_ONE - div_small(mul30(u2, t), RQ30(72));
    t = Q30_ONE - div_small(mul30(u2, t), RQ30(42));
    t = Q30_ONE - div_small(mul30(u2, t), RQ30(20));
    t = Q30_ONE - div_small(mul30(u2, t), RQ30(6));
    *s = mul30(u, t);
    t = Q30_ONE - div_small(u2, RQ30(182));
    t = Q30_ONE - div_small(mul30(u2, t), RQ30(132));
    t = Q30_ONE - div_small(mul30(u2, t), RQ30(90));
    t = Q30_ONE - div_small(mul30(u2, t), RQ30(56));
    t = Q30_ONE - div_small(mul30(u2, t), RQ30(30));
    t = Q30_ONE - div_small(mul30(u2, t), RQ30(12));
    t = Q30_ONE - div_small(mul30(u2, t), RQ30(2));
    *c = t;
}

void marv_q16_sincos(marv_q16 a, marv_q16 *s, marv_q16 *c)
{
    /* r = a - k 2 pi in Q32 with k the nearest integer to a / (2 pi): |r| <= pi; 2 pi in Q32
     * keeps the reduction's error below 2^-20 rad for every |a| < 32768 */
    const int64_t a32 = (int64_t)a * (int64_t)MARV_Q16_ONE;
    /* k, the nearest integer to |a| / (2 pi), as |a| * (2^32 / 2 pi) / 2^48 (a product, not a
     * 64-bit division; off by one at most next to a half-integer, which leaves |r| a few
     * ulps beyond pi: folded below like any r beyond pi/2) */
    const int64_t k = shr_round(((a32 >= 0) ? (int64_t)a : -(int64_t)a) * Q32_INV_TWO_PI, 48u);
    const int64_t r32 = (a32 >= 0) ? (a32 - (k * Q32_TWO_PI)) : (a32 + (k * Q32_TWO_PI));
    const int64_t r = shr_round(r32, 2u);
    int64_t sv;
    int64_t cv;
    if (r > Q30_HALF_PI) {
        sincos_q30(Q30_PI - r, &sv, &cv); /* sin(pi - r) = sin r, cos(pi - r) = -cos r */
        cv = -cv;
    } else if (r < -Q30_HALF_PI) {
        sincos_q30(-Q30_PI - r, &sv, &cv); /* sin(-pi - r) = sin r, cos(-pi - r) = -cos r */
        cv = -cv;
    } else {
        sincos_q30(r, &sv, &cv);
    }
    if (s != NULL) {
        *s = q30_to_q16(sv);
    }
    if (c != NULL) {
        *c = q30_to_q16(cv);
    }
}

marv_q16 marv_q16_sin(marv_q16 a)
{
    marv_q16 s;
    marv_q16 c;
    marv_q16_sincos(a, &s, &c);
    return s;
}

marv_q16 marv_q16_cos(marv_q16 a)
{
    marv_q16 s;
    marv_q16 c;
    marv_q16_sincos(a, &s, &c);
    return c;
}

/* atan t for 0 <= t <= 1 (Q30): beyond tan(pi/8), atan t = pi/4 + atan((t - 1)/(t + 1));
 * then the series to t^15 (|t| <= tan(pi/8): truncation below 1.2e-7). */
static int64_t atan_q30(int64_t t)
{
    int64_t base = 0;
    int64_t x = t;
    int64_t x2;
    int64_t q;
    if (t > Q30_TAN_PI_8) {
        base = Q30_QUARTER_PI;
        x = -div_round((Q30_ONE - t) * Q30_ONE, Q30_ONE + t);
    }
    x2 = mul30(x, x);
    q = RQ30(15);
    q = RQ30(13) - mul30(x2, q);
    q = RQ30(11) - mul30(x2, q);
    q = RQ30(9) - mul30(x2, q);
    q = RQ30(7) - mul30(x2, q);
    q = RQ30(5) - mul30(x2, q);
    q = RQ30(3) - mul30(x2, q);
    q = Q30_ONE - mul30(x2, q);
    return base + mul30(x, q);
}

marv_q16 marv_q16_atan2(marv_q16 y, marv_q16 x)
{
    const int64_t ax = (x < 0) ? -(int64_t)x : (int64_t)x;
    const int64_t ay = (y < 0) ? -(int64_t)y : (int64_t)y;
    int64_t ang;
    if ((ax == 0) && (ay == 0)) {
        return 0;
    }
    if (ay <= ax) {
        ang = atan_q30(div_round(ay * Q30_ONE, ax));
    } else {
        ang = Q30_HALF_PI - atan_q30(div_round(ax * Q30_ONE, ay));
    }
    if (x < 0) {
        ang = Q30_PI - ang;
    }
    if (y < 0) {
        ang = -ang;
    }
    return q30_to_q16(ang);
}

/* e^-y in Q30 for 0 <= y < 19 given in Q16: y log2(e) = n + f, e^-y = 2^-n e^(-f ln 2), the
 * series of e^-z for 0 <= z < ln 2 to z^8 (truncation below 1.1e-7). */
static int64_t exp_neg_q30(int64_t y16)
{
    const int64_t w = shr_round(y16 * Q30_LOG2E, 16u); /* < 2^52 / 2^16 */
    const uint64_t uw = (uint64_t)w; /* w >= 0 */
    const uint64_t un = uw >> 30u;
    const int64_t n = (int64_t)un;
    const int64_t z = mul30(w - (n * Q30_ONE), Q30_LN2);
    int64_t p = Q30_ONE - div_small(z, RQ30(8));
    p = Q30_ONE - div_small(mul30(z, p), RQ30(7));
    p = Q30_ONE - div_small(mul30(z, p), RQ30(6));
    p = Q30_ONE - div_small(mul30(z, p), RQ30(5));
    p = Q30_ONE - div_small(mul30(z, p), RQ30(4));
    p = Q30_ONE - div_small(mul30(z, p), RQ30(3));
    p = Q30_ONE - div_small(mul30(z, p), RQ30(2));
    p = Q30_ONE - mul30(z, p);
    return (n > 0) ? shr_round(p, (uint32_t)n) : p; /* p / 2^n, n <= 26 */
}

marv_q16 marv_q16_tanh(marv_q16 a)
{
    const int64_t ax = (a < 0) ? -(int64_t)a : (int64_t)a;
    int64_t e;
    int64_t t;
    if (ax >= Q16_TANH_ONE) {
        return (a < 0) ? -MARV_Q16_ONE : MARV_Q16_ONE;
    }
    /* tanh |a| = (1 - e^-2|a|) / (1 + e^-2|a|) */
    e = exp_neg_q30(ax * 2);
    t = div_round((Q30_ONE - e) * Q30_ONE, Q30_ONE + e);
    return q30_to_q16((a < 0) ? -t : t);
}
