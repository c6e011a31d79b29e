/* Unit tests of the math shim's own transcendental functions (marv_math.h / marv_math.c):
 * marv_sin, marv_cos, marv_sincos and marv_tanh against libm's double-precision sin, cos and
 * tanh over dense grids, the identity sin^2 + cos^2 = 1, and the edge cases. */
#include <check.h>
#include <float.h>
#include <math.h>
#include <stdlib.h>

#include "marv/marv_math.h"

#define TRIG_TOL 2.0e-7 /* absolute, about 2 ulp of 1 */

/* Largest absolute error of marv_sin/marv_cos (and sincos's agreement with them) over n
 * points spread evenly over [lo, hi]; the points are taken in float, the reference in double
 * at the same float argument. */
static double trig_max_err(double lo, double hi, long n)
{
    double worst = 0.0;
    long i;
    for (i = 0; i <= n; ++i) {
        const float x = (float)(lo + (hi - lo) * (double)i / (double)n);
        const double es = fabs((double)marv_sin(x) - sin((double)x));
        const double ec = fabs((double)marv_cos(x) - cos((double)x));
        float s;
        float c;
        marv_sincos(x, &s, &c);
        ck_assert_msg(s == marv_sin(x) && c == marv_cos(x), "sincos != sin,cos at %.9g", (double)x);
        if (es > worst) {
            worst = es;
        }
        if (ec > worst) {
            worst = ec;
        }
    }
    return worst;
}

START_TEST(test_sin_cos_dense_small)
{
    /* 2,000,001 points over [-100, 100] rad (step 1e-4) */
    const double e = trig_max_err(-100.0, 100.0, 2000000L);
    ck_assert_msg(e <= TRIG_TOL, "max error %.3g over [-100, 100]", e);
}
END_TEST

START_TEST(test_sin_cos_dense_core_range)
{
    /* the core's range, densely: [-2pi, 2pi] */
    const double e = trig_max_err(-2.0 * M_PI, 2.0 * M_PI, 1000000L);
    ck_assert_msg(e <= TRIG_TOL, "max error %.3g over [-2pi, 2pi]", e);
}
END_TEST

START_TEST(test_sin_cos_up_to_max_arg)
{
    /* |x| up to MARV_TRIG_MAX_ARG = 1e5: the reduction stays exact enough */
    const double e = trig_max_err(-1.0e5, 1.0e5, 2000000L);
    ck_assert_msg(e <= TRIG_TOL, "max error %.3g over [-1e5, 1e5]", e);
}
END_TEST

START_TEST(test_sin_cos_every_float_near_zero_crossings)
{
    /* every float in a neighbourhood of k pi/2 for k = -64..64 (the hardest reduction cases) */
    int k;
    for (k = -64; k <= 64; ++k) {
        const float c0 = (float)((double)k * M_PI_2);
        float x = c0;
        int j;
        for (j = 0; j < 200; ++j) {
            x = nextafterf(x, -FLT_MAX);
        }
        for (j = 0; j < 400; ++j) {
            ck_assert_msg(fabs((double)marv_sin(x) - sin((double)x)) <= TRIG_TOL, "sin(%.9g)",
                          (double)x);
            ck_assert_msg(fabs((double)marv_cos(x) - cos((double)x)) <= TRIG_TOL, "cos(%.9g)",
                          (double)x);
            x = nextafterf(x, FLT_MAX);
        }
    }
}
END_TEST

START_TEST(test_pythagoras)
{
    long i;
    for (i = 0; i <= 200000L; ++i) {
        const float x = (float)(-100.0 + 200.0 * (double)i / 200000.0);
        float s;
        float c;
        double n;
        marv_sincos(x, &s, &c);
        n = (double)s * (double)s + (double)c * (double)c;
        ck_assert_msg(fabs(n - 1.0) <= 4.0e-7, "sin^2+cos^2-1 = %.3g at %.9g", n - 1.0, (double)x);
        ck_assert(fabsf(s) <= 1.0f && fabsf(c) <= 1.0f);
    }
}
END_TEST

START_TEST(test_edge_cases)
{
    float s;
    float c;
    const float hp = (float)M_PI_2;
    ck_assert(marv_sin(0.0f) == 0.0f);
    ck_assert(marv_cos(0.0f) == 1.0f);
    ck_assert(fabs((double)marv_sin(hp) - 1.0) <= 1e-7);
    ck_assert(fabs((double)marv_cos(hp) - cos((double)hp)) <= 1e-9); /* -4.37e-8: the float's offset */
    ck_assert(fabs((double)marv_sin(-hp) + 1.0) <= 1e-7);
    ck_assert(fabs((double)marv_cos(-hp) - cos((double)hp)) <= 1e-9);
    ck_assert(fabs((double)marv_sin((float)M_PI) - sin((double)(float)M_PI)) <= 1e-9);
    ck_assert(fabs((double)marv_cos((float)M_PI) + 1.0) <= 1e-7);
    /* tiny arguments: exact */
    ck_assert(marv_sin(1e-20f) == 1e-20f);
    ck_assert(marv_cos(1e-20f) == 1.0f);
    /* non-finite: 0 */
    ck_assert(marv_sin(NAN) == 0.0f);
    ck_assert(marv_cos(NAN) == 0.0f);
    ck_assert(marv_sin(INFINITY) == 0.0f);
    ck_assert(marv_cos(-INFINITY) == 0.0f);
    marv_sincos(NAN, &s, &c);
    ck_assert(s == 0.0f && c == 0.0f);
    marv_sincos(INFINITY, &s, &c);
    ck_assert(s == 0.0f && c == 0.0f);
    /* huge (beyond MARV_TRIG_MAX_ARG): bounded, on the unit circle */
    {
        const float huge[] = {1.0e5f * 1.5f, 1.0e6f, -3.0e7f, 1.0e20f, -FLT_MAX, FLT_MAX};
        size_t i;
        for (i = 0; i < sizeof(huge) / sizeof(huge[0]); ++i) {
            marv_sincos(huge[i], &s, &c);
            ck_assert(isfinite(s) && isfinite(c));
            ck_assert(fabs((double)s * s + (double)c * c - 1.0) <= 4e-7);
        }
        /* just beyond 1e5 the fold keeps the phase within ~ulp(x) * 1 */
        marv_sincos(1.5e5f, &s, &c);
        ck_assert(fabs((double)s - sin(1.5e5)) <= 0.01);
    }
}
END_TEST

START_TEST(test_tanh)
{
    long i;
    double worst = 0.0;
    double worst_rel_small = 0.0;
    for (i = 0; i <= 2000000L; ++i) {
        const float x = (float)(-20.0 + 40.0 * (double)i / 2000000.0);
        const double ref = tanh((double)x);
        const double e = fabs((double)marv_tanh(x) - ref);
        if (e > worst) {
            worst = e;
        }
        if (fabs(ref) > 0.0 && fabs((double)x) < 0.55) {
            const double r = e / fabs(ref);
            if (r > worst_rel_small) {
                worst_rel_small = r;
            }
        }
    }
    ck_assert_msg(worst <= TRIG_TOL, "tanh max abs error %.3g", worst);
    ck_assert_msg(worst_rel_small <= 3.0e-7, "tanh max rel error %.3g for |x| < 0.55",
                  worst_rel_small);
    ck_assert(marv_tanh(0.0f) == 0.0f);
    ck_assert(marv_tanh(1e-20f) == 1e-20f);
    ck_assert(marv_tanh(9.0f) == 1.0f);
    ck_assert(marv_tanh(-50.0f) == -1.0f);
    ck_assert(marv_tanh(INFINITY) == 1.0f);
    ck_assert(marv_tanh(-INFINITY) == -1.0f);
    ck_assert(isnan(marv_tanh(NAN)));
    ck_assert(marv_tanh(-0.3f) == -marv_tanh(0.3f));
    ck_assert(marv_tanh(2.0f) == -marv_tanh(-2.0f));
}
END_TEST

/* marv_u64_div against the compiler's 64-bit division: edges and 100,000 pseudo-random pairs
 * (a fixed xorshift sequence), every width of numerator and divisor. */
START_TEST(test_u64_div)
{
    uint64_t x = 0x9E3779B97F4A7C15u;
    int k;
    ck_assert_uint_eq(marv_u64_div(0u, 7u), 0u);
    ck_assert_uint_eq(marv_u64_div(6u, 7u), 0u);
    ck_assert_uint_eq(marv_u64_div(7u, 7u), 1u);
    ck_assert_uint_eq(marv_u64_div(UINT64_MAX, 1u), UINT64_MAX);
    ck_assert_uint_eq(marv_u64_div(UINT64_MAX, 0xFFFFFFFFu), UINT64_MAX / 0xFFFFFFFFu);
    ck_assert_uint_eq(marv_u64_div(0x100000000u, 1000u), 0x100000000u / 1000u);
    ck_assert_uint_eq(marv_u64_div(12345u, 0u), UINT64_MAX); /* guarded */
    for (k = 0; k < 100000; ++k) {
        uint64_t n;
        uint32_t d;
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        n = x >> (k % 64);
        d = (uint32_t)(x >> 32) >> (k % 32);
        if (d == 0u) {
            d = 1u;
        }
        ck_assert_uint_eq(marv_u64_div(n, d), n / d);
    }
}
END_TEST

static Suite *math_suite(void)
{
    Suite *s = suite_create("marv_math");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 60);
    tcase_add_test(tc, test_sin_cos_dense_small);
    tcase_add_test(tc, test_sin_cos_dense_core_range);
    tcase_add_test(tc, test_sin_cos_up_to_max_arg);
    tcase_add_test(tc, test_sin_cos_every_float_near_zero_crossings);
    tcase_add_test(tc, test_pythagoras);
    tcase_add_test(tc, test_edge_cases);
    tcase_add_test(tc, test_tanh);
    tcase_add_test(tc, test_u64_div);
    suite_add_tcase(s, tc);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(math_suite());
    int failed;
    srunner_run_all(sr, CK_NORMAL);
    failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}
