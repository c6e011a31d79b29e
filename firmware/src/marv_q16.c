/* Q16.16 fixed-point arithmetic and math shim. See marv_q16.h.
 *
 * Internally the transcendental functions work in Q30 (value * 2^30), held in int64_t; their
 * series run on reduced arguments, where every Q30 operand and product of mul30 stays below
 * 2^31 in magnitude (|x| <= pi/4 for sin/cos, <= 1 for atan, < ln 2 for exp), so mul30 works
 * in 32-bit operations (16-bit halves). Series (sin, cos, atan, exp) are evaluated by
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

/* round(a b / 2^30) of a, b < 2^31 by 16-bit halves: four 16 x 16 -> 32-bit products and a
 * 64-bit sum kept in two 32-bit words (a Cortex-M0+ has no 32 x 32 -> 64-bit multiply; the
 * library's 64-bit multiply costs several times this). The result is < 2^32. */
static inline uint32_t mul30_u(uint32_t a, uint32_t b)
{
    const uint32_t ah = a >> 16;
    const uint32_t al = a & 0xFFFFu;
    const uint32_t bh = b >> 16;
    const uint32_t bl = b & 0xFFFFu;
    const uint32_t m1 = ah * bl; /* < 2^31 */
    const uint32_t m2 = al * bh; /* < 2^31 */
    uint32_t lo = al * bl;
    uint32_t hi = ah * bh; /* < 2^30 */
    uint32_t t = m1 << 16;
    lo += t;
    hi += ((lo < t) ? 1u : 0u) + (m1 >> 16);
    t = m2 << 16;
    lo += t;
    hi += ((lo < t) ? 1u : 0u) + (m2 >> 16);
    lo += 0x20000000u; /* + 2^29: rounds to nearest, ties up (of the magnitude) */
    hi += (lo < 0x20000000u) ? 1u : 0u;
    return (hi << 2) | (lo >> 30);
}

/* a * b in Q30, rounded (ties away from zero), for |a|, |b| < 2^31 and |a b| < 2^61 (every
 * caller: the series run on reduced arguments, |values| <= 2 in Q30), in 32-bit operations. */
static inline int64_t mul30(int64_t a, int64_t b)
{
    const int32_t a32 = (int32_t)a;
    const int32_t b32 = (int32_t)b;
    const uint32_t ua = (a32 < 0) ? (0u - (uint32_t)a32) : (uint32_t)a32;
    const uint32_t ub = (b32 < 0) ? (0u - (uint32_t)b32) : (uint32_t)b32;
    const uint32_t m = mul30_u(ua, ub); /* < 2^31 for the callers' ranges */
    const int32_t r = (int32_t)m;
    return (int64_t)(((a32 < 0) != (b32 < 0)) ? -r : r);
}

/* 1/n! in Q30, rounded: the sin and cos series (sin: 1/3!, 1/5!, ..., 1/11!; cos: 1/2!, ...,
 * 1/12!; the smallest carry their 0.5 LSB of Q30, below 1e-9 of the result) */
#define SIN_C3 ((int64_t)178956971)
#define SIN_C5 ((int64_t)8947849)
#define SIN_C7 ((int64_t)213044)
#define SIN_C9 ((int64_t)2959)
#define SIN_C11 ((int64_t)27)
#define COS_C2 ((int64_t)536870912)
#define COS_C4 ((int64_t)44739243)
#define COS_C6 ((int64_t)1491308)
#define COS_C8 ((int64_t)26631)
#define COS_C10 ((int64_t)296)
#define COS_C12 ((int64_t)2)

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
    /* round(|a| 2^16 / |b|) in 32-bit operations: the whole part of |a| / |b| by one 32-bit
     * division, then the 16 fraction bits by restoring division (the remainder stays below
     * |b| < 2^31, so doubling it never overflows), then the rounding bit from the remainder */
    const uint32_t ua = (a < 0) ? (0u - (uint32_t)a) : (uint32_t)a;
    const uint32_t ub = (b < 0) ? (0u - (uint32_t)b) : (uint32_t)b;
    const uint32_t max = (uint32_t)MARV_Q16_MAX;
    uint32_t q;
    if (b == 0) {
        return fallback;
    }
    q = ua / ub;
    if (q >= 0x8000u) {
        q = max; /* |a / b| >= 32768: saturated */
    } else {
        uint32_t r = ua - (q * ub);
        if (ub <= 0xFFFFu) {
            /* |b| < 1: r 2^16 < 2^32, the 16 fraction bits by one more 32-bit division */
            const uint32_t rs = r << 16;
            const uint32_t f = rs / ub;
            q = (q << 16) | f;
            r = rs - (f * ub);
        } else if (ub <= 0xFFFFFFu) {
            /* |b| < 256: r 2^8 < 2^32, the fraction bits by two 32-bit divisions of 8 each */
            uint32_t rs = r << 8;
            const uint32_t f1 = rs / ub;
            uint32_t f2;
            r = rs - (f1 * ub);
            rs = r << 8;
            f2 = rs / ub;
            r = rs - (f2 * ub);
            q = (q << 16) | (f1 << 8) | f2;
        } else {
            uint32_t i;
            for (i = 0u; i < 16u; ++i) {
                q <<= 1;
                r <<= 1; /* r < ub <= 2^31: 2 r < 2^32 */
                if (r >= ub) {
                    r -= ub;
                    q |= 1u;
                }
            }
        }
        if ((r >= (ub - r)) && (q < max)) {
            q += 1u; /* the remainder is at least half of |b|: rounds up (ties away from 0) */
        }
    }
    return ((a < 0) != (b < 0)) ? -(marv_q16)q : (marv_q16)q;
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

/* sin u and cos u for |u| <= pi/4 (Q30), Taylor series to u^11 / u^12 (truncation below
 * (pi/4)^13 / 13! = 7e-13). */
static void sincos_q30(int64_t u, int64_t *s, int64_t *c)
{
    const int64_t u2 = mul30(u, u);
    /* Horner's rule on the coefficients +-1/n! in Q30: one product a term */
    int64_t t = SIN_C9 - mul30(u2, SIN_C11);
    t = SIN_C7 - mul30(u2, t);
    t = SIN_C5 - mul30(u2, t);
    t = SIN_C3 - mul30(u2, t);
    t = Q30_ONE - mul30(u2, t);
    *s = mul30(u, t);
    t = COS_C10 - mul30(u2, COS_C12);
    t = COS_C8 - mul30(u2, t);
    t = COS_C6 - mul30(u2, t);
    t = COS_C4 - mul30(u2, t);
    t = COS_C2 - mul30(u2, t);
    *c = Q30_ONE - mul30(u2, t);
}

void marv_q16_sincos(marv_q16 a, marv_q16 *s, marv_q16 *c)
{
    /* r = a - k 2 pi in Q32 with k the nearest integer to a / (2 pi): |r| <= pi; 2 pi in Q32
     * keeps the reduction's error below 2^-20 rad for every |a| < 32768 */
    const int64_t a32 = (int64_t)a * (int64_t)MARV_Q16_ONE;
    /* k, the nearest integer to |a| / (2 pi), as |a| * (2^32 / 2 pi) / 2^48 (a product, not a
     * 64-bit division; off by one at most next to a half-integer, which leaves |r| a few
     * ulps beyond pi: folded below like any r beyond pi/2) */
    const int64_t k = ((a <= MARV_Q16_PI) && (a >= -MARV_Q16_PI))
                          ? 0 /* already in [-pi, pi]: the common case, no product */
                          : shr_round(((a32 >= 0) ? (int64_t)a : -(int64_t)a) * Q32_INV_TWO_PI,
                                      48u);
    const int64_t r32 = (k == 0) ? a32
                                 : ((a32 >= 0) ? (a32 - (k * Q32_TWO_PI)) : (a32 + (k * Q32_TWO_PI)));
    const int64_t r = shr_round(r32, 2u);
    int64_t sv;
    int64_t cv;
    /* r = x + n pi/2 with |x| <= pi/4 (the series' products then stay in 32 bits) */
    if (r > Q30_QUARTER_PI) {
        if (r > (3 * Q30_QUARTER_PI)) {
            sincos_q30(r - Q30_PI, &sv, &cv); /* r = x + pi: sin r = -sin x, cos r = -cos x */
            sv = -sv;
            cv = -cv;
        } else {
            sincos_q30(r - Q30_HALF_PI, &cv, &sv); /* r = x + pi/2: sin r = cos x, cos r = -sin x */
            cv = -cv;
        }
    } else if (r < -Q30_QUARTER_PI) {
        if (r < (-3 * Q30_QUARTER_PI)) {
            sincos_q30(r + Q30_PI, &sv, &cv); /* r = x - pi */
            sv = -sv;
            cv = -cv;
        } else {
            sincos_q30(r + Q30_HALF_PI, &cv, &sv); /* r = x - pi/2: sin r = -cos x, cos r = sin x */
            sv = -sv;
        }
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
