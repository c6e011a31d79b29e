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

/* a * b in Q30, rounded; |a|, |b| < 2^32. */
static int64_t mul30(int64_t a, int64_t b)
{
    return div_round(a * b, Q30_ONE);
}

/* Q30 to Q16, rounded. */
static marv_q16 q30_to_q16(int64_t v)
{
    return marv_q16_sat(div_round(v, (int64_t)16384));
}

marv_q16 marv_q16_sat(int64_t v)
{
    marv_q16 r;
    if (v > (int64_t)MARV_Q16_MAX) {
        r = MARV_Q16_MAX;
    } else if (v < (int64_t)MARV_Q16_MIN) {
        r = MARV_Q16_MIN;
    } else {
        r = (marv_q16)v;
    }
    return r;
}

marv_q16 marv_q16_add(marv_q16 a, marv_q16 b)
{
    return marv_q16_sat((int64_t)a + (int64_t)b);
}

marv_q16 marv_q16_sub(marv_q16 a, marv_q16 b)
{
    return marv_q16_sat((int64_t)a - (int64_t)b);
}

marv_q16 marv_q16_mul(marv_q16 a, marv_q16 b)
{
    return marv_q16_sat(div_round((int64_t)a * (int64_t)b, (int64_t)MARV_Q16_ONE));
}

marv_q16 marv_q16_div(marv_q16 a, marv_q16 b, marv_q16 fallback)
{
    const int64_t n = (int64_t)a * (int64_t)MARV_Q16_ONE;
    const int64_t d = (int64_t)b;
    int64_t q;
    if (b == 0) {
        return fallback;
    }
    if (d > 0) {
        q = div_round(n, d);
    } else {
        q = -div_round(n, -d);
    }
    return marv_q16_sat(q);
}

marv_q16 marv_q16_neg(marv_q16 a)
{
    return marv_q16_sat(-(int64_t)a);
}

marv_q16 marv_q16_abs(marv_q16 a)
{
    const int64_t v = (int64_t)a;
    return marv_q16_sat((v < 0) ? -v : v);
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
    int64_t t = Q30_ONE - div_round(u2, 156);
    t = Q30_ONE - div_round(mul30(u2, t), 110);
    t = Q30_ONE - div_round(mul30(u2, t), 72);
    t = Q30_ONE - div_round(mul30(u2, t), 42);
    t = Q30_ONE - div_round(mul30(u2, t), 20);
    t = Q30_ONE - div_round(mul30(u2, t), 6);
    *s = mul30(u, t);
    t = Q30_ONE - div_round(u2, 182);
    t = Q30_ONE - div_round(mul30(u2, t), 132);
    t = Q30_ONE - div_round(mul30(u2, t), 90);
    t = Q30_ONE - div_round(mul30(u2, t), 56);
    t = Q30_ONE - div_round(mul30(u2, t), 30);
    t = Q30_ONE - div_round(mul30(u2, t), 12);
    t = Q30_ONE - div_round(mul30(u2, t), 2);
    *c = t;
}

void marv_q16_sincos(marv_q16 a, marv_q16 *s, marv_q16 *c)
{
    /* r = a - k 2 pi in Q32 with k the nearest integer to a / (2 pi): |r| <= pi; 2 pi in Q32
     * keeps the reduction's error below 2^-20 rad for every |a| < 32768 */
    const int64_t a32 = (int64_t)a * (int64_t)MARV_Q16_ONE;
    const int64_t k = div_round((a32 >= 0) ? a32 : -a32, Q32_TWO_PI);
    const int64_t r32 = (a32 >= 0) ? (a32 - (k * Q32_TWO_PI)) : (a32 + (k * Q32_TWO_PI));
    const int64_t r = div_round(r32, (int64_t)4);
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
    q = div_round(Q30_ONE, 15);
    q = div_round(Q30_ONE, 13) - mul30(x2, q);
    q = div_round(Q30_ONE, 11) - mul30(x2, q);
    q = div_round(Q30_ONE, 9) - mul30(x2, q);
    q = div_round(Q30_ONE, 7) - mul30(x2, q);
    q = div_round(Q30_ONE, 5) - mul30(x2, q);
    q = div_round(Q30_ONE, 3) - mul30(x2, q);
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
    const int64_t w = div_round(y16 * Q30_LOG2E, (int64_t)MARV_Q16_ONE); /* < 2^52 / 2^16 */
    const int64_t n = w / Q30_ONE;
    const int64_t z = mul30(w - (n * Q30_ONE), Q30_LN2);
    uint64_t scale;
    int64_t p = Q30_ONE - div_round(z, 8);
    p = Q30_ONE - div_round(mul30(z, p), 7);
    p = Q30_ONE - div_round(mul30(z, p), 6);
    p = Q30_ONE - div_round(mul30(z, p), 5);
    p = Q30_ONE - div_round(mul30(z, p), 4);
    p = Q30_ONE - div_round(mul30(z, p), 3);
    p = Q30_ONE - div_round(mul30(z, p), 2);
    p = Q30_ONE - mul30(z, p);
    scale = (uint64_t)1u << (uint64_t)n; /* n <= 26 */
    return div_round(p, (int64_t)scale);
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
