/**
 * @file marv_math.h
 * @brief The math shim: every transcendental function and every guarded operation of the core.
 *
 * All core modules do their math through these functions only, so that a fixed-point build can
 * later replace this one file. Guards: division by a value whose magnitude is below
 * MARV_EPS returns the caller's fallback; sqrt of a negative value returns 0; atan2(0,0)
 * returns 0.
 *
 * sin, cos, sincos and tanh are the core's own single-precision implementations
 * (src/marv_math.c: Cody-Waite reduction and minimax polynomials; about 1e-7 absolute error,
 * a few ulp). They keep newlib's sinf/cosf/tanhf, and with them fdlibm's large-argument
 * reduction __kernel_rem_pio2f (a 416-byte stack frame), out of the image.
 */
#ifndef MARV_MATH_H
#define MARV_MATH_H

#include <math.h>

#include "marv_types.h"

/** Smallest magnitude accepted as a divisor. */
#define MARV_EPS MARV_R(1e-6)

/** Largest |x| (rad) for which marv_sin/marv_cos/marv_sincos reduce the argument exactly
 * enough for ~1e-7 absolute accuracy. Beyond it the argument is first folded by
 * fmodf(x, 2 pi as float), which adds a phase error below half an ulp of x. */
#define MARV_TRIG_MAX_ARG MARV_R(1e5)

/** sin x; NaN or infinite x gives 0. */
marv_real marv_sin(marv_real x);
/** cos x; NaN or infinite x gives 0. */
marv_real marv_cos(marv_real x);
/** Both sin x and cos x with one argument reduction; NaN or infinite x gives 0 for both. */
void marv_sincos(marv_real x, marv_real *s, marv_real *c);
/** tanh x; tanh(NaN) is NaN, tanh(+-Inf) is +-1. */
marv_real marv_tanh(marv_real x);
static inline marv_real marv_fabs(marv_real x) { return fabsf(x); }

/** Largest integral value not greater than x (floorf). */
static inline marv_real marv_floor(marv_real x) { return floorf(x); }

/** Non-zero when x is neither NaN nor infinite. */
static inline int marv_isfinite(marv_real x) { return isfinite(x) ? 1 : 0; }

/** sqrt guarded: a negative (or NaN) argument gives 0. */
static inline marv_real marv_sqrt(marv_real x) { return (x > MARV_R(0.0)) ? sqrtf(x) : MARV_R(0.0); }

/** atan2 guarded: (0,0) and non-finite arguments give 0. */
static inline marv_real marv_atan2(marv_real y, marv_real x)
{
    if (!marv_isfinite(y) || !marv_isfinite(x) || (y == MARV_R(0.0) && x == MARV_R(0.0))) {
        return MARV_R(0.0);
    }
    return atan2f(y, x);
}

/** num/den, or `fallback` when |den| < MARV_EPS or the quotient is not finite. */
static inline marv_real marv_div(marv_real num, marv_real den, marv_real fallback)
{
    marv_real q;
    if (!(marv_fabs(den) >= MARV_EPS)) {
        return fallback;
    }
    q = num / den;
    return marv_isfinite(q) ? q : fallback;
}

static inline marv_real marv_min(marv_real a, marv_real b) { return (a < b) ? a : b; }
static inline marv_real marv_max(marv_real a, marv_real b) { return (a > b) ? a : b; }

/** Clamp x to [lo, hi]; NaN gives lo. */
static inline marv_real marv_clamp(marv_real x, marv_real lo, marv_real hi)
{
    if (!(x >= lo)) {
        return lo;
    }
    return (x > hi) ? hi : x;
}

/** x rounded to the nearest integer (halves away from zero), saturated to [lo, hi]; NaN gives
 *  0 (clamped into [lo, hi]). For engineering units on the bus (mm/s, mrad/s, milli-units). */
static inline int32_t marv_round_sat_i32(marv_real x, int32_t lo, int32_t hi)
{
    marv_real v = x;
    int32_t r;
    if (!(v == v)) {
        v = MARV_R(0.0);
    }
    if (v <= (marv_real)lo) {
        return lo;
    }
    if (v >= (marv_real)hi) {
        return hi;
    }
    r = (int32_t)(v < MARV_R(0.0) ? v - MARV_R(0.5) : v + MARV_R(0.5));
    return (r < lo) ? lo : ((r > hi) ? hi : r);
}

/** Wrap an angle to (-pi, pi]. Non-finite input gives 0. */
static inline marv_real marv_wrap_angle(marv_real a)
{
    marv_real w = a;
    if (!marv_isfinite(w)) {
        return MARV_R(0.0);
    }
    if (w > MARV_PI || w <= -MARV_PI) {
        w = fmodf(w + MARV_PI, MARV_TWO_PI);
        if (w < MARV_R(0.0)) {
            w += MARV_TWO_PI;
        }
        w -= MARV_PI;
        if (w <= -MARV_PI) {
            w = MARV_PI;
        }
    }
    return w;
}

/** floor(n / d) of unsigned integers by shift and subtract, UINT64_MAX for d == 0: the node's
 *  rare 64-bit time divisions without the C library's 64-bit division (about 700 bytes of
 *  flash on a Cortex-M). At most 64 iterations. */
uint64_t marv_u64_div(uint64_t n, uint32_t d);

#endif /* MARV_MATH_H */
