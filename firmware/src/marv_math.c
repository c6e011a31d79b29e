/**
 * @file marv_math.c
 * @brief The transcendental functions of the math shim (marv_math.h) that the core computes
 * itself instead of taking them from libm: sin, cos, sincos and tanh in single precision.
 *
 * Why: newlib's sinf/cosf carry fdlibm's large-argument reduction (__kernel_rem_pio2f, a
 * 416-byte stack frame) and cost about 45 % of a control step on the Cortex-M4F; tanhf pulls
 * in expm1f. The core only passes angles and path parameters of a few radians.
 *
 * sin/cos: the argument is reduced to r in [-pi/4, pi/4] (a little beyond at rounding ties)
 * with k = nearest integer of x * 2/pi and a four-part Cody-Waite split of pi/2. The first
 * three parts have at most 8 significant bits, so k * part is exact for |k| < 2^16, and
 * x - k*C1 and the next subtraction are exact too; the reduction error is below about one ulp
 * of r. Then fixed minimax polynomials (coefficients fitted for this file with a Lawson
 * iteration in double precision, relative error of sin 3.8e-9, absolute error of cos 1e-10
 * on [-pi/4, pi/4], before float rounding).
 *
 * Range: the result is accurate (about 1e-7 absolute, a few ulp) for |x| <= MARV_TRIG_MAX_ARG
 * (1e5 rad). Beyond that x is first folded with fmodf(x, 2pi as float); the phase error that
 * adds is below half an ulp of x itself, i.e. below the uncertainty of the argument. A NaN
 * or infinite argument gives 0 (sin and cos both).
 *
 * tanh: an odd minimax polynomial for |x| < 0.55, 1 - 2/(e^(2|x|) + 1) up to |x| < 9 with
 * e^y = 2^k * 2^f (2^f by a minimax polynomial on [-1/2, 1/2], 2^k through the exponent
 * bits), +-1 beyond (tanh(9) rounds to 1 in float). tanh(NaN) is NaN, tanh(+-Inf) = +-1.
 *
 * No globals, no heap; C99 with the core's strict warning flags.
 */
#include <stdint.h>
#include <string.h>

#include "marv/marv_math.h"

#if !MARV_FIXED /* the fixed-point build takes these from marv_q16.c (marv_math.h) */

/* pi/2 = C1 + C2 + C3 + C4 (C1..C3: 8 significant bits each; remainder ~5e-17). */
#define PIO2_C1 MARV_R(1.5703125)              /* 0x3fc90000 */
#define PIO2_C2 MARV_R(4.825592041015625e-4)   /* 0x39fd0000 */
#define PIO2_C3 MARV_R(1.2665987014770508e-6)  /* 0x35aa0000 */
#define PIO2_C4 MARV_R(9.920936294705030e-10)  /* 0x30885a31 */
#define TWO_OVER_PI MARV_R(0.63661977236758134308)

/* sin r = r + r^3 (S1 + S2 r^2 + S3 r^4) on [-pi/4, pi/4]. */
#define SIN_S1 MARV_R(-0.16666654609554168)
#define SIN_S2 MARV_R(0.008332160762135735)
#define SIN_S3 MARV_R(-0.00019515283223213345)
/* cos r = 1 - r^2/2 + r^4 (C1 + C2 r^2 + C3 r^4) on [-pi/4, pi/4]. */
#define COS_C1 MARV_R(0.04166664686642262)
#define COS_C2 MARV_R(-0.0013887367514920145)
#define COS_C3 MARV_R(2.4438451512730343e-05)

/* Reduce x (finite) to r in about [-pi/4, pi/4]; returns the quadrant k mod 4. */
static uint32_t reduce(marv_real x, marv_real *r)
{
    marv_real xr = x;
    marv_real q;
    marv_real kf;
    int32_t k;
    if (!(marv_fabs(xr) <= MARV_TRIG_MAX_ARG)) {
        xr = fmodf(xr, MARV_TWO_PI);
    }
    if (marv_fabs(xr) <= MARV_R(0.78539816339744830962)) {
        *r = xr;
        return 0u;
    }
    q = xr * TWO_OVER_PI;
    k = (int32_t)((q >= MARV_R(0.0)) ? (q + MARV_R(0.5)) : (q - MARV_R(0.5)));
    kf = (marv_real)k;
    *r = (((xr - kf * PIO2_C1) - kf * PIO2_C2) - kf * PIO2_C3) - kf * PIO2_C4;
    return (uint32_t)k & 3u;
}

static marv_real sin_poly(marv_real r)
{
    const marv_real z = r * r;
    return r + r * z * (SIN_S1 + z * (SIN_S2 + z * SIN_S3));
}

static marv_real cos_poly(marv_real r)
{
    const marv_real z = r * r;
    return (MARV_R(1.0) - MARV_R(0.5) * z) + z * z * (COS_C1 + z * (COS_C2 + z * COS_C3));
}

void marv_sincos(marv_real x, marv_real *s, marv_real *c)
{
    marv_real r;
    marv_real sr;
    marv_real cr;
    uint32_t n;
    if (!marv_isfinite(x)) {
        *s = MARV_R(0.0);
        *c = MARV_R(0.0);
        return;
    }
    n = reduce(x, &r);
    sr = sin_poly(r);
    cr = cos_poly(r);
    switch (n) {
    case 0u:
        *s = sr;
        *c = cr;
        break;
    case 1u:
        *s = cr;
        *c = -sr;
        break;
    case 2u:
        *s = -sr;
        *c = -cr;
        break;
    default:
        *s = -cr;
        *c = sr;
        break;
    }
}

marv_real marv_sin(marv_real x)
{
    marv_real r;
    uint32_t n;
    marv_real v;
    if (!marv_isfinite(x)) {
        return MARV_R(0.0);
    }
    n = reduce(x, &r);
    v = ((n & 1u) != 0u) ? cos_poly(r) : sin_poly(r);
    return ((n & 2u) != 0u) ? -v : v;
}

marv_real marv_cos(marv_real x)
{
    marv_real r;
    uint32_t n;
    marv_real v;
    if (!marv_isfinite(x)) {
        return MARV_R(0.0);
    }
    n = reduce(x, &r);
    v = ((n & 1u) != 0u) ? sin_poly(r) : cos_poly(r);
    return (((n + 1u) & 2u) != 0u) ? -v : v;
}

/* tanh x = x + x^3 (T1 + T2 x^2 + ... + T5 x^8) for |x| < 0.55 (relative error 1e-9). */
#define TANH_T1 MARV_R(-0.3333331756030352)
#define TANH_T2 MARV_R(0.1333258615772179)
#define TANH_T3 MARV_R(-0.05385231175998317)
#define TANH_T4 MARV_R(0.02107168613790775)
#define TANH_T5 MARV_R(-0.006274248934893386)
/* 2^f = 1 + f (E1 + E2 f + ... + E6 f^5) for |f| <= 1/2 (relative error 2e-9). */
#define EXP2_E1 MARV_R(0.6931472026983703)
#define EXP2_E2 MARV_R(0.24022647934247823)
#define EXP2_E3 MARV_R(0.055503328439015266)
#define EXP2_E4 MARV_R(0.0096184357941001)
#define EXP2_E5 MARV_R(0.001339871795024301)
#define EXP2_E6 MARV_R(0.00015353507103016092)
#define LOG2E MARV_R(1.44269504088896340736)

marv_real marv_tanh(marv_real x)
{
    const marv_real ax = marv_fabs(x);
    marv_real t;
    if (x != x) {
        return x; /* NaN */
    }
    if (ax < MARV_R(0.55)) {
        const marv_real z = x * x;
        return x + x * z * (TANH_T1 + z * (TANH_T2 + z * (TANH_T3 + z * (TANH_T4 + z * TANH_T5))));
    }
    if (ax < MARV_R(9.0)) {
        /* e^(2|x|) = 2^y, y in [1.58, 26): y = k + f, |f| <= 1/2. */
        const marv_real y = MARV_R(2.0) * ax * LOG2E;
        const int32_t k = (int32_t)(y + MARV_R(0.5));
        const marv_real f = y - (marv_real)k;
        const uint32_t bits = ((uint32_t)k + 127u) << 23; /* k in [2, 26] */
        marv_real p2k;
        marv_real e;
        /* cppcheck-suppress misra-c2012-21.15 ; copies the bits of a uint32_t into a float of the same size (4 bytes): the defined way to build 2^k from its IEEE-754 exponent field (a pointer cast would break 11.3 and strict aliasing) */
        (void)memcpy(&p2k, &bits, sizeof(p2k));
        e = p2k * (MARV_R(1.0) +
                   f * (EXP2_E1 +
                        f * (EXP2_E2 + f * (EXP2_E3 + f * (EXP2_E4 + f * (EXP2_E5 + f * EXP2_E6))))));
        t = MARV_R(1.0) - MARV_R(2.0) / (e + MARV_R(1.0));
    } else {
        t = MARV_R(1.0);
    }
    return (x < MARV_R(0.0)) ? -t : t;
}

#endif /* !MARV_FIXED */

uint64_t marv_u64_div(uint64_t n, uint32_t d)
{
    uint64_t q = 0u;
    uint64_t r = 0u;
    int i;
    if (d == 0u) {
        return UINT64_MAX;
    }
    if (n < (uint64_t)d) {
        return 0u;
    }
    if (n <= 0xFFFFFFFFu) {
        const uint32_t q32 = (uint32_t)n / d; /* a 32-bit division (one instruction on the M4) */
        return (uint64_t)q32;
    }
    for (i = 63; i >= 0; --i) {
        r = (r << 1) | ((n >> (uint32_t)i) & 1u);
        if (r >= d) {
            r -= d;
            q |= (uint64_t)1u << (uint32_t)i;
        }
    }
    return q;
}
