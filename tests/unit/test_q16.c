/* Unit tests of the Q16.16 fixed-point shim (marv_q16.h): every function against double libm
 * over dense grids of its whole domain (each input an exact Q16.16 value, the reference
 * computed in double at that value), the saturation bounds, the guards, identities. Each
 * accuracy test prints the largest error it measured (the figures in marv_q16.h). The asan
 * preset runs this suite with UBSan aborting on any signed overflow or bad shift. */
#include <check.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include "marv/marv_q16.h"

#define LSB (1.0 / 65536.0)

static double d(marv_q16 q) { return (double)q / 65536.0; }

/* The nearest Q16.16 value, saturated (the reference's own rounding). */
static double rq(double v)
{
    const double m = 32767.0 + 65535.0 / 65536.0;
    const double r = floor(v * 65536.0 + 0.5) / 65536.0;
    return r > m ? m : (r < -m ? -m : r);
}

/* A deterministic sequence of int32 values spread over the whole range. */
static uint32_t g_rng = 12345u;
static int32_t next_q(void)
{
    g_rng = g_rng * 1664525u + 1013904223u;
    return (int32_t)(g_rng ^ (g_rng >> 16)) / ((g_rng & 8u) ? 1 : 4096);
}

START_TEST(test_constants_and_conversion)
{
    ck_assert_int_eq(MARV_Q16_ONE, 65536);
    ck_assert_int_eq(MARV_Q16_C(0.35), 22938); /* 0.35 * 65536 = 22937.6 */
    ck_assert_int_eq(MARV_Q16_C(-0.35), -22938);
    ck_assert(fabs(d(MARV_Q16_PI) - M_PI) <= 0.5 * LSB);
    ck_assert(fabs(d(MARV_Q16_HALF_PI) - M_PI / 2.0) <= 0.5 * LSB);
    ck_assert(fabs(d(MARV_Q16_TWO_PI) - 2.0 * M_PI) <= 0.5 * LSB);
    ck_assert_int_eq(MARV_Q16_MIN, -MARV_Q16_MAX);
}
END_TEST

START_TEST(test_add_sub_saturate)
{
    long i;
    ck_assert_int_eq(marv_q16_add(MARV_Q16_MAX, 1), MARV_Q16_MAX);
    ck_assert_int_eq(marv_q16_add(MARV_Q16_MIN, -1), MARV_Q16_MIN);
    ck_assert_int_eq(marv_q16_sub(MARV_Q16_MIN, MARV_Q16_MAX), MARV_Q16_MIN);
    ck_assert_int_eq(marv_q16_sub(INT32_MIN, 0), MARV_Q16_MIN); /* the one value outside */
    ck_assert_int_eq(marv_q16_neg(INT32_MIN), MARV_Q16_MAX);
    ck_assert_int_eq(marv_q16_abs(INT32_MIN), MARV_Q16_MAX);
    ck_assert_int_eq(marv_q16_neg(MARV_Q16_MAX), MARV_Q16_MIN);
    for (i = 0; i < 200000; ++i) {
        const int32_t a = next_q();
        const int32_t b = next_q();
        const int64_t s = (int64_t)a + b;
        const int64_t m = (int64_t)a - b;
        ck_assert_int_eq(marv_q16_add(a, b), s > INT32_MAX ? INT32_MAX : (s < -INT32_MAX ? -INT32_MAX : s));
        ck_assert_int_eq(marv_q16_sub(a, b), m > INT32_MAX ? INT32_MAX : (m < -INT32_MAX ? -INT32_MAX : m));
    }
}
END_TEST

START_TEST(test_mul_div_round_to_nearest_and_saturate)
{
    double wm = 0.0;
    double wd = 0.0;
    long i;
    for (i = 0; i < 400000; ++i) {
        const int32_t a = next_q();
        const int32_t b = next_q();
        /* against the exact product (rounding: at most half an LSB), or where it is beyond
         * the range against the bound (rq saturates like the shim) */
        const double pe = d(a) * d(b);
        const double em = fabs(d(marv_q16_mul(a, b)) - (fabs(pe) < 32767.0 ? pe : rq(pe)));
        wm = em > wm ? em : wm;
        if (fabs(d(a) * d(b)) >= 32768.0) {
            ck_assert(abs(marv_q16_mul(a, b)) == MARV_Q16_MAX); /* saturated, sign kept */
            ck_assert((marv_q16_mul(a, b) > 0) == ((a > 0) == (b > 0)));
        }
        if (b != 0) {
            const double q = d(a) / d(b);
            const double ed = fabs(d(marv_q16_div(a, b, 0)) - (fabs(q) < 32767.0 ? q : rq(q)));
            wd = ed > wd ? ed : wd;
            if (fabs(q) >= 32768.0) {
                ck_assert(abs(marv_q16_div(a, b, 0)) == MARV_Q16_MAX);
            }
        }
    }
    printf("q16: mul max error %.3g (%.2f LSB), div max error %.3g (%.2f LSB)\n", wm, wm / LSB,
           wd, wd / LSB);
    ck_assert_msg(wm <= 0.5 * LSB + 1e-12, "mul error %g", wm);
    ck_assert_msg(wd <= 0.5 * LSB + 1e-12, "div error %g", wd);
    /* exact cases and the guard */
    ck_assert_int_eq(marv_q16_mul(MARV_Q16_C(1.5), MARV_Q16_C(-2.0)), MARV_Q16_C(-3.0));
    ck_assert_int_eq(marv_q16_div(MARV_Q16_C(1.0), MARV_Q16_C(3.0), 0), 21845);
    ck_assert_int_eq(marv_q16_div(MARV_Q16_C(-1.0), MARV_Q16_C(3.0), 0), -21845);
    ck_assert_int_eq(marv_q16_div(MARV_Q16_C(1.0), 0, 77), 77);
    ck_assert_int_eq(marv_q16_div(MARV_Q16_MAX, 1, 0), MARV_Q16_MAX);
    ck_assert_int_eq(marv_q16_div(MARV_Q16_MIN, 1, 0), MARV_Q16_MIN);
    ck_assert_int_eq(marv_q16_div(INT32_MIN, -1, 0), MARV_Q16_MAX);
}
END_TEST

START_TEST(test_sqrt)
{
    double w = 0.0;
    int32_t a;
    for (a = 1; a > 0 && a < INT32_MAX - 9973; a += 9973) {
        const double e = fabs(d(marv_q16_sqrt(a)) - sqrt(d(a)));
        w = e > w ? e : w;
    }
    for (a = 1; a < 200000; ++a) { /* small arguments, every value */
        const double e = fabs(d(marv_q16_sqrt(a)) - sqrt(d(a)));
        w = e > w ? e : w;
    }
    printf("q16: sqrt max error %.3g (%.2f LSB)\n", w, w / LSB);
    ck_assert_msg(w <= 0.5 * LSB + 1e-9, "sqrt error %g", w);
    ck_assert_int_eq(marv_q16_sqrt(MARV_Q16_C(4.0)), MARV_Q16_C(2.0));
    ck_assert_int_eq(marv_q16_sqrt(MARV_Q16_C(2.0)), 92682); /* 1.41421 * 65536 = 92681.9 */
    ck_assert_int_eq(marv_q16_sqrt(0), 0);
    ck_assert_int_eq(marv_q16_sqrt(-65536), 0);
    ck_assert_int_eq(marv_q16_sqrt(INT32_MIN), 0);
    ck_assert(fabs(d(marv_q16_sqrt(MARV_Q16_MAX)) - sqrt(d(MARV_Q16_MAX))) <= 0.5 * LSB);
}
END_TEST

START_TEST(test_sin_cos)
{
    double w = 0.0;
    double wid = 0.0;
    int64_t a;
    /* [-50, 50] rad at 1/4096 rad, then the whole range at a coarse step */
    for (a = -50 * 65536; a <= 50 * 65536; a += 16) {
        marv_q16 s;
        marv_q16 c;
        const double x = d((marv_q16)a);
        double e;
        marv_q16_sincos((marv_q16)a, &s, &c);
        ck_assert_int_eq(s, marv_q16_sin((marv_q16)a));
        ck_assert_int_eq(c, marv_q16_cos((marv_q16)a));
        e = fabs(d(s) - sin(x));
        w = e > w ? e : w;
        e = fabs(d(c) - cos(x));
        w = e > w ? e : w;
        e = fabs(d(s) * d(s) + d(c) * d(c) - 1.0);
        wid = e > wid ? e : wid;
    }
    for (a = -(int64_t)INT32_MAX; a <= INT32_MAX; a += 104729) {
        const double x = d((marv_q16)a);
        double e = fabs(d(marv_q16_sin((marv_q16)a)) - sin(x));
        w = e > w ? e : w;
        e = fabs(d(marv_q16_cos((marv_q16)a)) - cos(x));
        w = e > w ? e : w;
    }
    printf("q16: sin/cos max error %.3g (%.2f LSB); |sin^2 + cos^2 - 1| max %.3g\n", w, w / LSB,
           wid);
    ck_assert_msg(w <= 0.5 * LSB + 1e-7, "sin/cos error %g", w);
    ck_assert_msg(wid <= 2.0 * LSB, "identity error %g", wid);
    /* exact values at the quadrant points */
    ck_assert_int_eq(marv_q16_sin(0), 0);
    ck_assert_int_eq(marv_q16_cos(0), MARV_Q16_ONE);
    ck_assert_int_eq(marv_q16_sin(MARV_Q16_HALF_PI), MARV_Q16_ONE);
    ck_assert(abs(marv_q16_cos(MARV_Q16_PI) + MARV_Q16_ONE) <= 1);
    /* odd and even */
    ck_assert_int_eq(marv_q16_sin(-12345), -marv_q16_sin(12345));
    ck_assert_int_eq(marv_q16_cos(-12345), marv_q16_cos(12345));
    /* NULL outputs are allowed */
    marv_q16_sincos(1000, (marv_q16 *)0, (marv_q16 *)0);
}
END_TEST

START_TEST(test_atan2)
{
    double w = 0.0;
    int32_t ix;
    int32_t iy;
    /* a polar grid: every direction at 1/2000 rad, radii from 1 LSB to the range's edge */
    for (ix = 0; ix < 12566; ++ix) {
        const double th = -M_PI + (double)ix * 5e-4;
        static const double radii[] = {3.1e-4, 0.01, 0.7, 1.0, 3.3, 100.0, 30000.0};
        for (iy = 0; iy < (int32_t)(sizeof(radii) / sizeof(radii[0])); ++iy) {
            const marv_q16 x = (marv_q16)lround(radii[iy] * cos(th) * 65536.0);
            const marv_q16 y = (marv_q16)lround(radii[iy] * sin(th) * 65536.0);
            double e;
            if (x == 0 && y == 0) {
                continue;
            }
            e = fabs(d(marv_q16_atan2(y, x)) - atan2(d(y), d(x)));
            if (e > M_PI) { /* the cut at +-pi: atan2(0-, -x) */
                e = fabs(e - 2.0 * M_PI);
            }
            w = e > w ? e : w;
        }
    }
    for (ix = -300; ix <= 300; ++ix) { /* small integers: the octant boundaries exactly */
        for (iy = -300; iy <= 300; ++iy) {
            if (ix != 0 || iy != 0) {
                const double e = fabs(d(marv_q16_atan2(iy, ix)) - atan2((double)iy, (double)ix));
                w = e > w ? e : w;
            }
        }
    }
    printf("q16: atan2 max error %.3g (%.2f LSB)\n", w, w / LSB);
    ck_assert_msg(w <= 0.5 * LSB + 1e-7, "atan2 error %g", w);
    ck_assert_int_eq(marv_q16_atan2(0, 0), 0);
    ck_assert_int_eq(marv_q16_atan2(0, MARV_Q16_ONE), 0);
    ck_assert(abs(marv_q16_atan2(0, -MARV_Q16_ONE) - MARV_Q16_PI) <= 1);
    ck_assert(abs(marv_q16_atan2(MARV_Q16_ONE, 0) - MARV_Q16_HALF_PI) <= 1);
    ck_assert(abs(marv_q16_atan2(-MARV_Q16_ONE, 0) + MARV_Q16_HALF_PI) <= 1);
    ck_assert(abs(marv_q16_atan2(MARV_Q16_MAX, MARV_Q16_MIN) - MARV_Q16_C(2.35619449)) <= 1);
    ck_assert(abs(marv_q16_atan2(INT32_MIN, INT32_MIN) + MARV_Q16_C(2.35619449)) <= 1);
}
END_TEST

START_TEST(test_tanh)
{
    double w = 0.0;
    int64_t a;
    for (a = -20 * 65536; a <= 20 * 65536; a += 7) {
        const double e = fabs(d(marv_q16_tanh((marv_q16)a)) - tanh(d((marv_q16)a)));
        w = e > w ? e : w;
    }
    for (a = -(int64_t)INT32_MAX; a <= INT32_MAX; a += 1000003) {
        const double e = fabs(d(marv_q16_tanh((marv_q16)a)) - tanh(d((marv_q16)a)));
        w = e > w ? e : w;
    }
    printf("q16: tanh max error %.3g (%.2f LSB)\n", w, w / LSB);
    ck_assert_msg(w <= 0.5 * LSB + 1e-7, "tanh error %g", w);
    ck_assert_int_eq(marv_q16_tanh(0), 0);
    ck_assert_int_eq(marv_q16_tanh(1), 1); /* tanh x = x for the smallest x */
    ck_assert_int_eq(marv_q16_tanh(MARV_Q16_MAX), MARV_Q16_ONE);
    ck_assert_int_eq(marv_q16_tanh(INT32_MIN), -MARV_Q16_ONE);
    ck_assert_int_eq(marv_q16_tanh(-777777), -marv_q16_tanh(777777));
}
END_TEST

int main(void)
{
    Suite *s = suite_create("q16");
    TCase *tc = tcase_create("core");
    SRunner *sr;
    int failed;
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, test_constants_and_conversion);
    tcase_add_test(tc, test_add_sub_saturate);
    tcase_add_test(tc, test_mul_div_round_to_nearest_and_saturate);
    tcase_add_test(tc, test_sqrt);
    tcase_add_test(tc, test_sin_cos);
    tcase_add_test(tc, test_atan2);
    tcase_add_test(tc, test_tanh);
    suite_add_tcase(s, tc);
    sr = srunner_create(s);
    srunner_run_all(sr, CK_NORMAL);
    failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}
