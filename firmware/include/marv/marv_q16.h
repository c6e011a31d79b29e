/**
 * @file marv_q16.h
 * @brief Q16.16 fixed-point arithmetic and math shim, for microcontrollers without an FPU
 *        (issue 13: the fixed-point build of the core builds on it).
 *
 * A marv_q16 is a signed 32-bit integer holding value * 65536: range +-32767.99998, resolution
 * 2^-16 = 1.53e-5. Every operation here
 *  - saturates: a result beyond the range is MARV_Q16_MAX or MARV_Q16_MIN (= -MARV_Q16_MAX, so
 *    that negation and abs never overflow), never wraps;
 *  - is defined C99 for every input: no signed overflow, no shift of a negative value, no
 *    division by zero (products and quotients of magnitudes in unsigned 32-bit halves, 64-bit
 *    intermediates where a value needs them; shifts of magnitudes only); the host build runs
 *    its tests under UBSan with overflow checks aborting;
 *  - rounds to nearest (ties away from zero) where a result is shortened;
 *  - uses integers only (no float, no libm): the M0+ has no FPU.
 *
 * Accuracy against double-precision libm, measured by tests/unit/test_q16.c over the ranges
 * given there (the test asserts these bounds and prints the measured maxima):
 *
 * | function | domain | max abs error (asserted) | measured |
 * |---|---|---|---|
 * | mul, div | full range, unsaturated results | 0.5 LSB (7.63e-6) | 0.5 LSB |
 * | sqrt | [0, 32768) | 0.5 LSB + 1e-9 | 7.63e-6 |
 * | sin, cos, sincos | any angle in range | 0.5 LSB + 1e-7 | 7.67e-6 |
 * | atan2 | any (y, x) | 0.5 LSB + 1e-7 | 7.64e-6 |
 * | tanh | any x | 0.5 LSB + 1e-7 | 7.66e-6 |
 *
 * That is: each result is the exact value rounded to Q16.16, give or take the series'
 * truncation (below 1.2e-7) and the argument reduction's (below 1e-6 rad at |a| = 32767).
 *
 * Guards as in marv_math.h: division by zero returns the caller's fallback; sqrt of a
 * negative value returns 0; atan2(0, 0) returns 0.
 */
#ifndef MARV_Q16_H
#define MARV_Q16_H

#include <stdint.h>

/** value * 65536 in a signed 32-bit integer. */
typedef int32_t marv_q16;

#define MARV_Q16_FRAC_BITS 16
#define MARV_Q16_ONE ((marv_q16)65536)
#define MARV_Q16_MAX ((marv_q16)INT32_MAX)
#define MARV_Q16_MIN ((marv_q16)(-INT32_MAX))

/** A compile-time constant from a numeric literal, rounded to nearest: MARV_Q16_C(0.35). */
#define MARV_Q16_C(x) ((marv_q16)(((x) * 65536.0) + (((x) >= 0.0) ? 0.5 : -0.5)))

/** pi, pi/2 and 2 pi in Q16.16 (rounded). */
#define MARV_Q16_PI ((marv_q16)205887)
#define MARV_Q16_HALF_PI ((marv_q16)102944)
#define MARV_Q16_TWO_PI ((marv_q16)411775)

/* The basic operations are inline (the node step does thousands of them; a call costs as
 * much as the operation on a Cortex-M0+), with 32-bit arithmetic wherever it suffices. */

/** v clamped to [MARV_Q16_MIN, MARV_Q16_MAX]. */
static inline marv_q16 marv_q16_sat(int64_t v)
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
/** a + b, saturated. */
static inline marv_q16 marv_q16_add(marv_q16 a, marv_q16 b)
{
    marv_q16 r;
    if ((b > 0) && (a > (MARV_Q16_MAX - b))) {
        r = MARV_Q16_MAX;
    } else if ((b < 0) && (a < (MARV_Q16_MIN - b))) {
        r = MARV_Q16_MIN;
    } else {
        r = a + b; /* within [MIN - 1, MAX]: no overflow (a, b >= INT32_MIN + 0) */
        if (r < MARV_Q16_MIN) {
            r = MARV_Q16_MIN; /* INT32_MIN + 0: only when a or b is INT32_MIN itself */
        }
    }
    return r;
}
/** -a (never overflows: MARV_Q16_MIN = -MARV_Q16_MAX); INT32_MIN gives MARV_Q16_MAX. */
static inline marv_q16 marv_q16_neg(marv_q16 a)
{
    return (a < MARV_Q16_MIN) ? MARV_Q16_MAX : -a;
}
/** a - b, saturated. */
static inline marv_q16 marv_q16_sub(marv_q16 a, marv_q16 b)
{
    marv_q16 r;
    if ((b < 0) && (a > (MARV_Q16_MAX + b))) {
        r = MARV_Q16_MAX;
    } else if ((b > 0) && (a < (MARV_Q16_MIN + b))) {
        r = MARV_Q16_MIN;
    } else if (b < MARV_Q16_MIN) {
        r = marv_q16_add(a, MARV_Q16_MAX); /* b = INT32_MIN: -b is one more than MAX */
    } else {
        r = a - b;
        if (r < MARV_Q16_MIN) {
            r = MARV_Q16_MIN;
        }
    }
    return r;
}
/** a * b, rounded (ties away from zero), saturated. 32-bit operations only: the magnitudes
 *  split in 16-bit halves, |a| |b| / 2^16 = hh 2^16 + uh vl + ul vh + (ul vl + 2^15) / 2^16
 *  (four 16 x 16 -> 32-bit products; a Cortex-M0+ has no 64-bit multiply). */
static inline marv_q16 marv_q16_mul(marv_q16 a, marv_q16 b)
{
    const uint32_t ua = (a < 0) ? (0u - (uint32_t)a) : (uint32_t)a;
    const uint32_t ub = (b < 0) ? (0u - (uint32_t)b) : (uint32_t)b;
    const uint32_t uh = ua >> 16;
    const uint32_t ul = ua & 0xFFFFu;
    const uint32_t vh = ub >> 16;
    const uint32_t vl = ub & 0xFFFFu;
    const uint32_t hh = uh * vh; /* <= 2^30 */
    const uint32_t max = (uint32_t)MARV_Q16_MAX;
    uint32_t r;
    if (hh >= 0x8000u) {
        r = max;
    } else {
        r = (hh << 16) + (uh * vl); /* each term < 2^31 */
        r = (r > max) ? max : (r + (ul * vh));
        r = (r > max) ? max : (r + (((ul * vl) + 0x8000u) >> 16));
        r = (r > max) ? max : r;
    }
    return ((a < 0) != (b < 0)) ? -(marv_q16)r : (marv_q16)r;
}
/** |a|; INT32_MIN gives MARV_Q16_MAX. */
static inline marv_q16 marv_q16_abs(marv_q16 a)
{
    return (a < 0) ? marv_q16_neg(a) : a;
}
/** a / b, rounded, saturated; `fallback` when b is 0. */
marv_q16 marv_q16_div(marv_q16 a, marv_q16 b, marv_q16 fallback);
/** n / d and (in *rem) n mod d, for d > 0: a 32-bit division when n < 2^32 (a Cortex-M0+ has
 *  no divider; its 64-bit division is a much longer library loop than the 32-bit one). */
static inline uint64_t marv_q16_udivmod(uint64_t n, uint32_t d, uint32_t *rem)
{
    uint64_t q;
    if (n <= 0xFFFFFFFFu) {
        const uint32_t n32 = (uint32_t)n;
        const uint32_t q32 = n32 / d;
        *rem = n32 - (q32 * d);
        q = (uint64_t)q32;
    } else {
        q = n / (uint64_t)d;
        *rem = (uint32_t)(n - (q * (uint64_t)d));
    }
    return q;
}
/** sqrt a, rounded; 0 for a <= 0. */
marv_q16 marv_q16_sqrt(marv_q16 a);
/** sin a and cos a (a in rad, any value) with one argument reduction. */
void marv_q16_sincos(marv_q16 a, marv_q16 *s, marv_q16 *c);
/** sin a (a in rad). */
marv_q16 marv_q16_sin(marv_q16 a);
/** cos a (a in rad). */
marv_q16 marv_q16_cos(marv_q16 a);
/** atan2(y, x) in [-pi, pi]; 0 for (0, 0). */
marv_q16 marv_q16_atan2(marv_q16 y, marv_q16 x);
/** tanh a. */
marv_q16 marv_q16_tanh(marv_q16 a);

#endif /* MARV_Q16_H */
