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
 *    division by zero (intermediates are int64_t; right shifts of signed values are written as
 *    divisions); the host build runs its tests under UBSan with overflow checks aborting;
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

/** v clamped to [MARV_Q16_MIN, MARV_Q16_MAX]. */
marv_q16 marv_q16_sat(int64_t v);
/** a + b, saturated. */
marv_q16 marv_q16_add(marv_q16 a, marv_q16 b);
/** a - b, saturated. */
marv_q16 marv_q16_sub(marv_q16 a, marv_q16 b);
/** a * b, rounded, saturated. */
marv_q16 marv_q16_mul(marv_q16 a, marv_q16 b);
/** a / b, rounded, saturated; `fallback` when b is 0. */
marv_q16 marv_q16_div(marv_q16 a, marv_q16 b, marv_q16 fallback);
/** -a (never overflows: MARV_Q16_MIN = -MARV_Q16_MAX); INT32_MIN gives MARV_Q16_MAX. */
marv_q16 marv_q16_neg(marv_q16 a);
/** |a|; INT32_MIN gives MARV_Q16_MAX. */
marv_q16 marv_q16_abs(marv_q16 a);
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
