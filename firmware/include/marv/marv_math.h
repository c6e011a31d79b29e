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

 * Fixed point (MARV_FIXED=1, marv_types.h): the same functions on Q16.16, built on marv_q16.h
 * (saturating, integer only; accuracy table there). The arithmetic and the comparisons of the
 * scalar (marv_add, marv_sub, marv_mul, marv_neg, marv_lt, ...) and its conversions
 * (marv_from_int, marv_trunc_i32, marv_to_float, ...) are functions of this file in both
 * builds: in the float build each is the one C operation it names, so that the float core's
 * results are those of the operators written out (no contraction: ISO C mode, -ffp-contract
 * off). What differs in fixed point:
 *  - no NaN or infinity: marv_isfinite is always true; a result beyond the range saturates
 *    at +-32767.99998 (never wraps);
 *  - MARV_EPS, the smallest divisor, is 1 LSB (2^-16): division by 0 gives the fallback,
 *    any other division is the saturated rounded quotient;
 *  - MARV_TRIG_MAX_ARG is the whole range (the reduction is exact enough everywhere).
 */
#ifndef MARV_MATH_H
#define MARV_MATH_H

#include <stdbool.h>

#include "marv_types.h"

#if MARV_FIXED
#include "marv_q16.h"
#else
#include <math.h>
#endif

#if !MARV_FIXED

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
    int32_t ri;
    if (!(v == v)) {
        v = MARV_R(0.0);
    }
    if (v <= (marv_real)lo) {
        return lo;
    }
    if (v >= (marv_real)hi) {
        return hi;
    }
    ri = (int32_t)(v < MARV_R(0.0) ? v - MARV_R(0.5) : v + MARV_R(0.5));
    return (ri < lo) ? lo : ((ri > hi) ? hi : ri);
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

/** a + b */
static inline marv_real marv_add(marv_real a, marv_real b) { return a + b; }
/** a - b */
static inline marv_real marv_sub(marv_real a, marv_real b) { return a - b; }
/** a * b */
static inline marv_real marv_mul(marv_real a, marv_real b) { return a * b; }
/** -a */
static inline marv_real marv_neg(marv_real a) { return -a; }
/** a < b (false if either is NaN; likewise the others) */
static inline bool marv_lt(marv_real a, marv_real b) { return a < b; }
/** a <= b */
static inline bool marv_le(marv_real a, marv_real b) { return a <= b; }
/** a > b */
static inline bool marv_gt(marv_real a, marv_real b) { return a > b; }
/** a >= b */
static inline bool marv_ge(marv_real a, marv_real b) { return a >= b; }
/** a == b */
static inline bool marv_eq(marv_real a, marv_real b) { return a == b; }
/** a != b (true if either is NaN) */
static inline bool marv_ne(marv_real a, marv_real b) { return a != b; }
/** a / b for a divisor the caller has validated (nonzero, the quotient in range): C's division
 *  in float (no guard: the code the float core had), marv_div(a, b, 0) in fixed point. */
static inline marv_real marv_quot(marv_real a, marv_real b) { return a / b; }
/** The integer n as a scalar (rounded to float; saturated to the range in fixed point). */
static inline marv_real marv_from_int(int32_t n) { return (marv_real)n; }
/** The scalar truncated toward zero to an integer, like a C cast; the caller keeps x within
 *  the range of int32_t (NaN: the caller's guard). */
static inline int32_t marv_trunc_i32(marv_real x) { return (int32_t)x; }
/** The scalar as a float (host code, reports, the replay's comparison). */
static inline float marv_to_float(marv_real x) { return x; }
/** A float as the scalar (saturated in fixed point; NaN gives 0 there). */
static inline marv_real marv_from_float(float f) { return f; }
/** The scalar as a double (hosted code only: the simulator, the mission loader). */
static inline double marv_to_double(marv_real x) { return (double)x; }
/** A double as the scalar (hosted code only; rounded, saturated in fixed point). */
static inline marv_real marv_from_double(double d) { return (marv_real)d; }
#else /* MARV_FIXED */

/** Smallest magnitude accepted as a divisor: 1 LSB in fixed point (only 0 is refused). */
#define MARV_EPS ((marv_real){1})

/** The reduction of marv_q16_sincos is exact enough over the whole range. */
#define MARV_TRIG_MAX_ARG ((marv_real){MARV_Q16_MAX})

/** The scalar of a Q16.16 integer. */
static inline marv_real marv_rq(int32_t q)
{
    marv_real r;
    r.q = q;
    return r;
}
static inline marv_real marv_add(marv_real a, marv_real b) { return marv_rq(marv_q16_add(a.q, b.q)); }
static inline marv_real marv_sub(marv_real a, marv_real b) { return marv_rq(marv_q16_sub(a.q, b.q)); }
static inline marv_real marv_mul(marv_real a, marv_real b) { return marv_rq(marv_q16_mul(a.q, b.q)); }
static inline marv_real marv_neg(marv_real a) { return marv_rq(marv_q16_neg(a.q)); }
static inline bool marv_lt(marv_real a, marv_real b) { return a.q < b.q; }
static inline bool marv_le(marv_real a, marv_real b) { return a.q <= b.q; }
static inline bool marv_gt(marv_real a, marv_real b) { return a.q > b.q; }
static inline bool marv_ge(marv_real a, marv_real b) { return a.q >= b.q; }
static inline bool marv_eq(marv_real a, marv_real b) { return a.q == b.q; }
static inline bool marv_ne(marv_real a, marv_real b) { return a.q != b.q; }
static inline marv_real marv_from_int(int32_t n)
{
    return marv_rq(marv_q16_sat((int64_t)n * (int64_t)MARV_Q16_ONE));
}
static inline int32_t marv_trunc_i32(marv_real x) { return x.q / MARV_Q16_ONE; }
static inline float marv_to_float(marv_real x) { return (float)x.q * (1.0f / 65536.0f); }
static inline marv_real marv_from_float(float f)
{
    const float v = f * 65536.0f;
    if (!(v == v)) {
        return marv_rq(0);
    }
    if (v >= 2147483647.0f) {
        return marv_rq(MARV_Q16_MAX);
    }
    if (v <= -2147483647.0f) {
        return marv_rq(MARV_Q16_MIN);
    }
    {
        /* v rounded to nearest, ties away from zero: the truncation, then its exact remainder
         * (v + 0.5f itself could round up for v just below a half) */
        const int32_t i = (int32_t)v;
        const float rem = v - (float)i;
        int32_t q = i;
        if (rem >= 0.5f) {
            q = i + 1;
        } else if (rem <= -0.5f) {
            q = i - 1;
        } else {
            /* nearer to the truncation */
        }
        return marv_rq(q);
    }
}
static inline double marv_to_double(marv_real x) { return (double)x.q / 65536.0; }
static inline marv_real marv_from_double(double d)
{
    const double v = d * 65536.0;
    if (!(v == v)) {
        return marv_rq(0);
    }
    if (v >= 2147483647.0) {
        return marv_rq(MARV_Q16_MAX);
    }
    if (v <= -2147483647.0) {
        return marv_rq(MARV_Q16_MIN);
    }
    return marv_rq((int32_t)((v >= 0.0) ? (v + 0.5) : (v - 0.5)));
}

static inline marv_real marv_sin(marv_real x) { return marv_rq(marv_q16_sin(x.q)); }
static inline marv_real marv_cos(marv_real x) { return marv_rq(marv_q16_cos(x.q)); }
static inline void marv_sincos(marv_real x, marv_real *s, marv_real *c)
{
    int32_t sq;
    int32_t cq;
    marv_q16_sincos(x.q, &sq, &cq);
    s->q = sq;
    c->q = cq;
}
static inline marv_real marv_tanh(marv_real x) { return marv_rq(marv_q16_tanh(x.q)); }
static inline marv_real marv_fabs(marv_real x) { return marv_rq(marv_q16_abs(x.q)); }

/** Largest integral value not greater than x (the fraction bits cleared toward -inf). */
static inline marv_real marv_floor(marv_real x)
{
    const int32_t frac = (int32_t)((uint32_t)x.q & 0xFFFFu);
    return marv_rq(x.q - frac); /* x.q - frac >= INT32_MIN + 1: no overflow */
}

static inline int marv_isfinite(marv_real x)
{
    (void)x;
    return 1;
}

static inline marv_real marv_sqrt(marv_real x) { return marv_rq(marv_q16_sqrt(x.q)); }
static inline marv_real marv_atan2(marv_real y, marv_real x) { return marv_rq(marv_q16_atan2(y.q, x.q)); }

/** num/den rounded and saturated, or `fallback` when den is 0. */
static inline marv_real marv_div(marv_real num, marv_real den, marv_real fallback)
{
    return marv_rq(marv_q16_div(num.q, den.q, fallback.q));
}

static inline marv_real marv_quot(marv_real a, marv_real b) { return marv_div(a, b, marv_rq(0)); }

static inline marv_real marv_min(marv_real a, marv_real b) { return (a.q < b.q) ? a : b; }
static inline marv_real marv_max(marv_real a, marv_real b) { return (a.q > b.q) ? a : b; }
static inline marv_real marv_clamp(marv_real x, marv_real lo, marv_real hi)
{
    if (x.q < lo.q) {
        return lo;
    }
    return (x.q > hi.q) ? hi : x;
}

/** x rounded to the nearest integer (halves away from zero), saturated to [lo, hi]. 32-bit
 *  operations only (no 64-bit division on a Cortex-M0+). */
static inline int32_t marv_round_sat_i32(marv_real x, int32_t lo, int32_t hi)
{
    const uint32_t m = (x.q < 0) ? (0u - (uint32_t)x.q) : (uint32_t)x.q; /* |x.q| */
    const int32_t a = (int32_t)((m >> 16) + (((m & 0xFFFFu) >= 0x8000u) ? 1u : 0u)); /* <= 32768 */
    const int32_t r = (x.q < 0) ? -a : a;
    return (r < lo) ? lo : ((r > hi) ? hi : r);
}

/** Wrap an angle to (-pi, pi] (pi as the Q16.16 integer 205887, 2 pi as 411775 = 2 pi.q + 1;
 *  32-bit operations only). */
static inline marv_real marv_wrap_angle(marv_real a)
{
    const int32_t pi = MARV_Q16_PI;
    const int32_t two_pi = MARV_Q16_TWO_PI;
    int32_t w = a.q;
    if (w > pi || w <= -pi) {
        w %= two_pi; /* (-2 pi, 2 pi) */
        if (w > pi) {
            w -= two_pi;
        }
        if (w <= -pi) {
            w += two_pi; /* (-pi, pi + 1 LSB] */
        }
        if (w > pi) {
            w = pi; /* pi + 1 LSB is pi within the rounding of pi itself */
        }
    }
    return marv_rq(w);
}

#endif /* MARV_FIXED */

/** floor(n / d) of unsigned integers by shift and subtract, UINT64_MAX for d == 0: the node's
 *  rare 64-bit time divisions without the C library's 64-bit division (about 700 bytes of
 *  flash on a Cortex-M). At most 64 iterations. */
uint64_t marv_u64_div(uint64_t n, uint32_t d);

#endif /* MARV_MATH_H */
