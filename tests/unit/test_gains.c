/* Unit tests of marv_gains: eqs. (26)-(28) for every reading (deg/rad, abs/positive,
 * nominal/compound), the activation condition, FIXED vs PAPER, the floor, validation. */
#include <check.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>

#include "marv/marv_gains.h"

#include "test_util.h"

#define DEG (3.14159265358979323846 / 180.0)


static marv_gains_params paper(void)
{
    marv_gains_params p;
    ck_assert_int_eq(marv_gains_default_params(&p, 2), MARV_OK);
    return p;
}

static marv_gains mk(const marv_gains_params *p)
{
    marv_gains g;
    ck_assert_int_eq(marv_gains_init(&g, p), MARV_OK);
    return g;
}

static const marv_real ZERO3[MARV_MAX_TRAILERS + 1] = {0};

START_TEST(test_defaults)
{
    marv_gains_params p = paper();
    marv_gains g;
    ck_assert_int_eq(p.method, MARV_GAINS_PAPER);
    ck_assert_int_eq(p.unit, MARV_GAINS_UNIT_DEG);
    ck_assert_int_eq(p.sign, MARV_GAINS_SIGN_ABS);
    ck_assert_int_eq(p.update, MARV_GAINS_UPDATE_NOMINAL);
    ck_assert_float_eq_tol(p.K1, 0.8, 1e-7);
    ck_assert_float_eq_tol(p.K2, 0.8, 1e-7);
    ck_assert_float_eq_tol(p.ku, 4.0, 1e-7);
    ck_assert_float_eq_tol(p.kw, 4.0, 1e-7);
    ck_assert_float_eq_tol(p.lambda_K1, 0.015, 1e-8);
    ck_assert_float_eq_tol(p.lambda_ku, 0.2, 1e-8);
    ck_assert_float_eq_tol(p.lambda_kw, 0.1, 1e-8);
    ck_assert_float_eq_tol(p.w0ref_threshold, 20 * DEG, 1e-7);
    ck_assert_int_eq(p.n_trailers, 2);
    ck_assert_float_eq_tol(p.psi_dot_threshold[0], 20 * DEG, 1e-7);
    ck_assert_float_eq_tol(p.psi_dot_threshold[1], 20 * DEG, 1e-7);
    ck_assert_float_eq_tol(p.psi_dot_threshold[2], 10 * DEG, 1e-7);
    ck_assert_float_eq_tol(p.gain_floor, 0.01, 1e-8);
    ck_assert_int_eq(marv_gains_validate(&p), MARV_OK);
    /* N = 4: 20, 20, 20, 20, 10 deg/s */
    ck_assert_int_eq(marv_gains_default_params(&p, MARV_MAX_TRAILERS), MARV_OK);
    ck_assert_float_eq_tol(p.psi_dot_threshold[MARV_MAX_TRAILERS - 1], 20 * DEG, 1e-7);
    ck_assert_float_eq_tol(p.psi_dot_threshold[MARV_MAX_TRAILERS], 10 * DEG, 1e-7);
    /* bad N: code, but usable N = 2 defaults */
    ck_assert_int_eq(marv_gains_default_params(&p, 0), MARV_GAINS_E_N);
    ck_assert_int_eq(p.n_trailers, 2);
    ck_assert_int_eq(marv_gains_validate(&p), MARV_OK);
    ck_assert_int_eq(marv_gains_default_params(NULL, 2), MARV_E_NULL);
    /* init: nominal, inactive */
    p = paper();
    g = mk(&p);
    ck_assert_float_eq(g.g.K1, p.K1);
    ck_assert_float_eq(g.g.ku, p.ku);
    ck_assert_int_eq(g.active, 0);
}
END_TEST

START_TEST(test_validation)
{
    marv_gains_params p;
    const float bad_pos[] = {0.0f, -1.0f, NAN, INFINITY};
    const float bad_nonneg[] = {-0.001f, NAN, INFINITY};
    int i;
    marv_gains g;
    for (i = 0; i < 4; ++i) {
        p = paper(); p.K1 = bad_pos[i];
        ck_assert_int_eq(marv_gains_validate(&p), -351);
        p = paper(); p.K2 = bad_pos[i];
        ck_assert_int_eq(marv_gains_validate(&p), -352);
        p = paper(); p.ku = bad_pos[i];
        ck_assert_int_eq(marv_gains_validate(&p), -353);
        p = paper(); p.kw = bad_pos[i];
        ck_assert_int_eq(marv_gains_validate(&p), -354);
        p = paper(); p.gain_floor = bad_pos[i];
        ck_assert_int_eq(marv_gains_validate(&p), -375);
    }
    for (i = 0; i < 3; ++i) {
        p = paper(); p.lambda_K1 = bad_nonneg[i];
        ck_assert_int_eq(marv_gains_validate(&p), -355);
        p = paper(); p.lambda_ku = bad_nonneg[i];
        ck_assert_int_eq(marv_gains_validate(&p), -356);
        p = paper(); p.lambda_kw = bad_nonneg[i];
        ck_assert_int_eq(marv_gains_validate(&p), -357);
        p = paper(); p.w0ref_threshold = bad_nonneg[i];
        ck_assert_int_eq(marv_gains_validate(&p), -358);
        p = paper(); p.psi_dot_threshold[0] = bad_nonneg[i];
        ck_assert_int_eq(marv_gains_validate(&p), -360);
        p = paper(); p.psi_dot_threshold[2] = bad_nonneg[i];
        ck_assert_int_eq(marv_gains_validate(&p), -362);
    }
    p = paper(); p.lambda_K1 = 0.0f; /* zero lambda: allowed */
    ck_assert_int_eq(marv_gains_validate(&p), MARV_OK);
    p = paper(); p.psi_dot_threshold[3] = NAN; /* beyond N: not checked */
    ck_assert_int_eq(marv_gains_validate(&p), MARV_OK);
    p.n_trailers = 3;
    ck_assert_int_eq(marv_gains_validate(&p), MARV_GAINS_E_PSIDOT_THR(3));
    p = paper(); p.gain_floor = 1.5f;
    ck_assert_int_eq(marv_gains_validate(&p), -375);
    p = paper(); p.gain_floor = 1.0f;
    ck_assert_int_eq(marv_gains_validate(&p), MARV_OK);
    p = paper(); p.n_trailers = 0;
    ck_assert_int_eq(marv_gains_validate(&p), -359);
    p = paper(); p.n_trailers = MARV_MAX_TRAILERS + 1;
    ck_assert_int_eq(marv_gains_validate(&p), -359);
    p = paper(); p.method = (marv_gains_method)7;
    ck_assert_int_eq(marv_gains_validate(&p), -371);
    p = paper(); p.unit = (marv_gains_unit_mode)-1;
    ck_assert_int_eq(marv_gains_validate(&p), -372);
    p = paper(); p.sign = (marv_gains_sign_mode)2;
    ck_assert_int_eq(marv_gains_validate(&p), -373);
    p = paper(); p.update = (marv_gains_update_mode)3;
    ck_assert_int_eq(marv_gains_validate(&p), -374);
    ck_assert_int_eq(marv_gains_validate(NULL), MARV_E_NULL);
    /* init refuses, update then reports not-initialised */
    ck_assert_int_eq(marv_gains_init(&g, &p), -374);
    ck_assert_int_eq(marv_gains_update(&g, 0.0f, ZERO3, NULL), -376);
    ck_assert_int_eq(marv_gains_init(NULL, &p), MARV_E_NULL);
    ck_assert_int_eq(marv_gains_init(&g, NULL), MARV_E_NULL);
}
END_TEST

/* Default reading: deg/s, |w0ref|, nominal. At 30 deg/s (by hand):
 * K1 = 0.8 / (1 + 0.015 * 30) = 0.8 / 1.45 = 0.551724138
 * ku = 4 / (1 + 0.2 * 30) = 4 / 7 = 0.571428571
 * kw = 4 / (1 + 0.1 * 30) = 4 / 4 = 1 */
START_TEST(test_deg_abs_nominal)
{
    marv_gains_params p = paper();
    marv_gains g = mk(&p);
    marv_gain_set s;
    const marv_real w30 = (marv_real)(30 * DEG);
    int k;
    for (k = 0; k < 3; ++k) { /* nominal update: the same every step */
        ck_assert_int_eq(marv_gains_update(&g, w30, ZERO3, &s), MARV_OK);
        ck_assert_float_eq_tol(s.K1, 0.551724138, 2e-6);
        ck_assert_float_eq_tol(s.ku, 0.571428571, 2e-6);
        ck_assert_float_eq_tol(s.kw, 1.0, 2e-6);
        ck_assert_float_eq_tol(s.K2, 0.8, 1e-7);
        ck_assert_int_eq(g.active, 1);
    }
    /* negative rate, |w0ref|: same gains */
    ck_assert_int_eq(marv_gains_update(&g, -w30, ZERO3, &s), MARV_OK);
    ck_assert_float_eq_tol(s.K1, 0.551724138, 2e-6);
    ck_assert_float_eq_tol(s.ku, 0.571428571, 2e-6);
    /* condition stops: back to nominal at once */
    ck_assert_int_eq(marv_gains_update(&g, (marv_real)(5 * DEG), ZERO3, &s), MARV_OK);
    ck_assert_float_eq_tol(s.K1, 0.8, 1e-7);
    ck_assert_float_eq_tol(s.ku, 4.0, 1e-7);
    ck_assert_float_eq_tol(s.kw, 4.0, 1e-7);
    ck_assert_int_eq(g.active, 0);
    /* out may be NULL; the state carries the gains */
    ck_assert_int_eq(marv_gains_update(&g, w30, ZERO3, NULL), MARV_OK);
    ck_assert_float_eq_tol(g.g.K1, 0.551724138, 2e-6);
}
END_TEST

/* rad/s reading at 30 deg/s = 0.523598776 rad/s (by hand):
 * K1 = 0.8 / 1.007853982 = 0.793765778   (drop < 1 %)
 * ku = 4 / 1.104719755 = 3.620827800
 * kw = 4 / 1.052359878 = 3.800981095 */
START_TEST(test_rad_abs_nominal)
{
    marv_gains_params p = paper();
    marv_gains g;
    marv_gain_set s;
    p.unit = MARV_GAINS_UNIT_RAD;
    g = mk(&p);
    ck_assert_int_eq(marv_gains_update(&g, (marv_real)(-30 * DEG), ZERO3, &s), MARV_OK);
    ck_assert_float_eq_tol(s.K1, 0.793765778, 2e-6);
    ck_assert_float_eq_tol(s.ku, 3.620827800, 4e-6);
    ck_assert_float_eq_tol(s.kw, 3.800981095, 4e-6);
    ck_assert_float_ge(s.K1, 0.8 * 0.99);
}
END_TEST

/* max(0, w0ref) reading: negative rates leave the divisor at 1 (gains nominal even though the
 * condition holds), positive rates as abs. */
START_TEST(test_positive_sign)
{
    marv_gains_params p = paper();
    marv_gains g;
    marv_gain_set s;
    p.sign = MARV_GAINS_SIGN_POSITIVE;
    g = mk(&p);
    ck_assert_int_eq(marv_gains_update(&g, (marv_real)(-30 * DEG), ZERO3, &s), MARV_OK);
    ck_assert_int_eq(g.active, 1);
    ck_assert_float_eq_tol(s.K1, 0.8, 1e-7);
    ck_assert_float_eq_tol(s.ku, 4.0, 1e-7);
    ck_assert_float_eq_tol(s.kw, 4.0, 1e-7);
    ck_assert_int_eq(marv_gains_update(&g, (marv_real)(30 * DEG), ZERO3, &s), MARV_OK);
    ck_assert_float_eq_tol(s.K1, 0.551724138, 2e-6);
    ck_assert_float_eq_tol(s.ku, 0.571428571, 2e-6);
    ck_assert_float_eq_tol(s.kw, 1.0, 2e-6);
    /* rad + positive: 0.8 / (1 + 0.015 * 0.523598776) */
    p.unit = MARV_GAINS_UNIT_RAD;
    g = mk(&p);
    ck_assert_int_eq(marv_gains_update(&g, (marv_real)(30 * DEG), ZERO3, &s), MARV_OK);
    ck_assert_float_eq_tol(s.K1, 0.793765778, 2e-6);
    ck_assert_int_eq(marv_gains_update(&g, (marv_real)(-30 * DEG), ZERO3, &s), MARV_OK);
    ck_assert_float_eq_tol(s.K1, 0.8, 1e-7);
}
END_TEST

/* compound: divide the previous step's gain while active, floor 1 % of nominal, reset when
 * inactive. 30 deg/s, deg, abs (by hand):
 * K1: 0.8/1.45 = 0.551724138, /1.45 = 0.380499406, /1.45 = 0.262413383
 * ku: 4/7 = 0.571428571, 4/49 = 0.081632653, 4/343 = 0.011661808 -> floor 0.04
 * kw: 4/4 = 1, 0.25, 0.0625, 0.015625 -> floor 0.04 */
START_TEST(test_compound)
{
    marv_gains_params p = paper();
    marv_gains g;
    marv_gain_set s;
    const marv_real w30 = (marv_real)(30 * DEG);
    p.update = MARV_GAINS_UPDATE_COMPOUND;
    g = mk(&p);
    ck_assert_int_eq(marv_gains_update(&g, w30, ZERO3, &s), MARV_OK);
    ck_assert_float_eq_tol(s.K1, 0.551724138, 2e-6);
    ck_assert_float_eq_tol(s.ku, 0.571428571, 2e-6);
    ck_assert_float_eq_tol(s.kw, 1.0, 2e-6);
    ck_assert_int_eq(marv_gains_update(&g, w30, ZERO3, &s), MARV_OK);
    ck_assert_float_eq_tol(s.K1, 0.380499406, 2e-6);
    ck_assert_float_eq_tol(s.ku, 0.081632653, 2e-6);
    ck_assert_float_eq_tol(s.kw, 0.25, 2e-6);
    ck_assert_int_eq(marv_gains_update(&g, w30, ZERO3, &s), MARV_OK);
    ck_assert_float_eq_tol(s.K1, 0.262413383, 2e-6);
    ck_assert_float_eq_tol(s.ku, 0.04, 1e-7);
    ck_assert_float_eq_tol(s.kw, 0.0625, 2e-6);
    ck_assert_int_eq(marv_gains_update(&g, w30, ZERO3, &s), MARV_OK);
    ck_assert_float_eq_tol(s.ku, 0.04, 1e-7);
    ck_assert_float_eq_tol(s.kw, 0.04, 1e-7);
    ck_assert_float_eq_tol(s.K2, 0.8, 1e-7);
    /* many steps: K1 sits on its floor, never 0 */
    {
        int k;
        for (k = 0; k < 200; ++k) {
            ck_assert_int_eq(marv_gains_update(&g, w30, ZERO3, &s), MARV_OK);
        }
        ck_assert_float_eq_tol(s.K1, 0.008, 1e-8);
    }
    /* condition stops: nominal again */
    ck_assert_int_eq(marv_gains_update(&g, 0.0f, ZERO3, &s), MARV_OK);
    ck_assert_float_eq_tol(s.K1, 0.8, 1e-7);
    ck_assert_float_eq_tol(s.ku, 4.0, 1e-7);
    ck_assert_float_eq_tol(s.kw, 4.0, 1e-7);
    /* rad + compound at 30 deg/s: 0.8 / 1.007853982^2 = 0.787580 */
    p.unit = MARV_GAINS_UNIT_RAD;
    g = mk(&p);
    ck_assert_int_eq(marv_gains_update(&g, w30, ZERO3, &s), MARV_OK);
    ck_assert_int_eq(marv_gains_update(&g, w30, ZERO3, &s), MARV_OK);
    ck_assert_float_eq_tol(s.K1, 0.8 / (1.007853982 * 1.007853982), 2e-6);
    /* positive + compound with a negative rate: divisor 1, the gain is held */
    p.unit = MARV_GAINS_UNIT_DEG;
    p.sign = MARV_GAINS_SIGN_POSITIVE;
    g = mk(&p);
    ck_assert_int_eq(marv_gains_update(&g, w30, ZERO3, &s), MARV_OK);
    ck_assert_int_eq(marv_gains_update(&g, -w30, ZERO3, &s), MARV_OK);
    ck_assert_float_eq_tol(s.K1, 0.551724138, 2e-6);
    /* reset */
    marv_gains_reset(&g);
    ck_assert_float_eq(g.g.K1, p.K1);
    ck_assert_int_eq(g.active, 0);
    marv_gains_reset(NULL);
}
END_TEST

START_TEST(test_condition)
{
    marv_gains_params p = paper();
    marv_gains g = mk(&p);
    marv_gain_set s;
    marv_real pd[MARV_MAX_TRAILERS + 1] = {0};
    /* w0ref = 15 deg/s is below its threshold; last trailer at 12 deg/s (> 10): active,
     * divisor from w0ref = 15 deg/s: K1 = 0.8/1.225 = 0.653061224, ku = 4/4 = 1,
     * kw = 4/2.5 = 1.6 */
    pd[2] = (marv_real)(12 * DEG);
    ck_assert_int_eq(marv_gains_update(&g, (marv_real)(15 * DEG), pd, &s), MARV_OK);
    ck_assert_int_eq(g.active, 1);
    ck_assert_float_eq_tol(s.K1, 0.653061224, 2e-6);
    ck_assert_float_eq_tol(s.ku, 1.0, 2e-6);
    ck_assert_float_eq_tol(s.kw, 1.6, 2e-6);
    /* last trailer at -12 deg/s: abs, active */
    pd[2] = (marv_real)(-12 * DEG);
    ck_assert_int_eq(marv_gains_update(&g, (marv_real)(15 * DEG), pd, &s), MARV_OK);
    ck_assert_int_eq(g.active, 1);
    /* trailer 1 at 15 deg/s (< 20) and last at 8 (< 10): inactive, nominal */
    pd[1] = (marv_real)(15 * DEG);
    pd[2] = (marv_real)(8 * DEG);
    ck_assert_int_eq(marv_gains_update(&g, (marv_real)(15 * DEG), pd, &s), MARV_OK);
    ck_assert_int_eq(g.active, 0);
    ck_assert_float_eq_tol(s.K1, 0.8, 1e-7);
    /* trailer 1 at -25 deg/s: active; w0ref = 0 gives divisor 1, gains nominal */
    pd[1] = (marv_real)(-25 * DEG);
    ck_assert_int_eq(marv_gains_update(&g, 0.0f, pd, &s), MARV_OK);
    ck_assert_int_eq(g.active, 1);
    ck_assert_float_eq_tol(s.K1, 0.8, 1e-7);
    /* tractor at 21 deg/s: active */
    pd[1] = 0.0f;
    pd[2] = 0.0f;
    pd[0] = (marv_real)(21 * DEG);
    ck_assert_int_eq(marv_gains_update(&g, (marv_real)(10 * DEG), pd, &s), MARV_OK);
    ck_assert_int_eq(g.active, 1);
    ck_assert_float_eq_tol(s.K1, 0.8 / 1.15, 2e-6);
    /* exactly at a threshold: strict '>', inactive */
    pd[0] = p.psi_dot_threshold[0];
    ck_assert_int_eq(marv_gains_update(&g, p.w0ref_threshold, pd, &s), MARV_OK);
    ck_assert_int_eq(g.active, 0);
    /* w0ref alone above: active */
    pd[0] = 0.0f;
    ck_assert_int_eq(marv_gains_update(&g, (marv_real)(-21 * DEG), pd, &s), MARV_OK);
    ck_assert_int_eq(g.active, 1);
    /* entries beyond N are ignored */
    pd[3] = 100.0f;
    ck_assert_int_eq(marv_gains_update(&g, 0.0f, pd, &s), MARV_OK);
    ck_assert_int_eq(g.active, 0);
    /* N = 3: element 3 gets the 10 deg/s threshold, element 2 now 20 deg/s */
    ck_assert_int_eq(marv_gains_default_params(&p, 3), MARV_OK);
    g = mk(&p);
    pd[3] = (marv_real)(12 * DEG);
    ck_assert_int_eq(marv_gains_update(&g, 0.0f, pd, &s), MARV_OK);
    ck_assert_int_eq(g.active, 1);
    pd[3] = 0.0f;
    pd[2] = (marv_real)(12 * DEG);
    ck_assert_int_eq(marv_gains_update(&g, 0.0f, pd, &s), MARV_OK);
    ck_assert_int_eq(g.active, 0);
}
END_TEST

START_TEST(test_fixed_method)
{
    marv_gains_params p = paper();
    marv_gains g;
    marv_gain_set s;
    marv_real pd[MARV_MAX_TRAILERS + 1] = {1.0f, 1.0f, 1.0f};
    p.method = MARV_GAINS_FIXED;
    p.update = MARV_GAINS_UPDATE_COMPOUND;
    g = mk(&p);
    ck_assert_int_eq(marv_gains_update(&g, 2.0f, pd, &s), MARV_OK);
    ck_assert_int_eq(marv_gains_update(&g, 2.0f, pd, &s), MARV_OK);
    ck_assert_float_eq(s.K1, p.K1);
    ck_assert_float_eq(s.K2, p.K2);
    ck_assert_float_eq(s.ku, p.ku);
    ck_assert_float_eq(s.kw, p.kw);
}
END_TEST

START_TEST(test_divisor_and_extremes)
{
    marv_gains_params p = paper();
    marv_gains g;
    marv_gain_set s;
    /* deg/abs: 1 + 0.2 * (0.5 rad/s = 28.64788976 deg/s) = 6.729577951 */
    ck_assert_float_eq_tol(marv_gains_divisor(&p, 0.2f, -0.5f), 6.729577951, 1e-5);
    p.unit = MARV_GAINS_UNIT_RAD;
    ck_assert_float_eq_tol(marv_gains_divisor(&p, 0.2f, -0.5f), 1.1, 1e-6);
    p.sign = MARV_GAINS_SIGN_POSITIVE;
    ck_assert_float_eq(marv_gains_divisor(&p, 0.2f, -0.5f), 1.0f);
    ck_assert_float_eq_tol(marv_gains_divisor(&p, 0.2f, 0.5f), 1.1, 1e-6);
    ck_assert_float_eq(marv_gains_divisor(NULL, 0.2f, 0.5f), 1.0f);
    ck_assert_float_eq(marv_gains_divisor(&p, NAN, 0.5f), 1.0f);
    ck_assert_float_eq(marv_gains_divisor(&p, 0.2f, INFINITY), 1.0f);
    /* negative lambda (invalid params) still cannot give a divisor < 1 */
    p.sign = MARV_GAINS_SIGN_ABS;
    ck_assert_float_eq(marv_gains_divisor(&p, -5.0f, 3.0f), 1.0f);
    /* absurd finite rate: deg conversion overflows, gains stop on the floor, never 0 */
    p = paper();
    g = mk(&p);
    ck_assert_int_eq(marv_gains_update(&g, 1e37f, ZERO3, &s), MARV_OK);
    ck_assert_float_eq_tol(s.K1, 0.008, 1e-9);
    ck_assert_float_eq_tol(s.ku, 0.04, 1e-8);
    ck_assert_float_eq_tol(s.kw, 0.04, 1e-8);
}
END_TEST

START_TEST(test_nonfinite_and_null)
{
    marv_gains_params p = paper();
    marv_gains g = mk(&p);
    marv_gain_set s;
    marv_real pd[MARV_MAX_TRAILERS + 1] = {0};
    ck_assert_int_eq(marv_gains_update(&g, (marv_real)(30 * DEG), ZERO3, &s), MARV_OK);
    /* non-finite: error, gains unchanged (the reduced ones) */
    ck_assert_int_eq(marv_gains_update(&g, NAN, ZERO3, &s), MARV_E_NONFINITE);
    ck_assert_float_eq_tol(s.K1, 0.551724138, 2e-6);
    pd[2] = INFINITY;
    ck_assert_int_eq(marv_gains_update(&g, 0.0f, pd, &s), MARV_E_NONFINITE);
    ck_assert_float_eq_tol(s.K1, 0.551724138, 2e-6);
    ck_assert_float_eq_tol(g.g.ku, 0.571428571, 2e-6);
    ck_assert_int_eq(marv_gains_update(&g, 0.0f, NULL, &s), MARV_E_NULL);
    ck_assert_int_eq(marv_gains_update(NULL, 0.0f, ZERO3, &s), MARV_E_NULL);
    ck_assert_float_eq(s.K1, 0.0f);
}
END_TEST

/* Every mode, random rates: gains always within [floor * nominal, nominal], K2 untouched. */
START_TEST(test_bounds_random)
{
    int mode, k;
    lcg_seed(555u);
    for (mode = 0; mode < 8; ++mode) {
        marv_gains_params p = paper();
        marv_gains g;
        p.unit = (mode & 1) ? MARV_GAINS_UNIT_RAD : MARV_GAINS_UNIT_DEG;
        p.sign = (mode & 2) ? MARV_GAINS_SIGN_POSITIVE : MARV_GAINS_SIGN_ABS;
        p.update = (mode & 4) ? MARV_GAINS_UPDATE_COMPOUND : MARV_GAINS_UPDATE_NOMINAL;
        g = mk(&p);
        for (k = 0; k < 2000; ++k) {
            marv_gain_set s;
            marv_real pd[MARV_MAX_TRAILERS + 1] = {0};
            int i;
            for (i = 0; i <= 2; ++i) {
                pd[i] = (marv_real)lcg_range(-1.0, 1.0);
            }
            ck_assert_int_eq(marv_gains_update(&g, (marv_real)lcg_range(-6.0, 6.0), pd, &s),
                             MARV_OK);
            ck_assert_float_ge(s.K1, 0.01f * p.K1 * 0.999f);
            ck_assert_float_le(s.K1, p.K1);
            ck_assert_float_ge(s.ku, 0.01f * p.ku * 0.999f);
            ck_assert_float_le(s.ku, p.ku);
            ck_assert_float_ge(s.kw, 0.01f * p.kw * 0.999f);
            ck_assert_float_le(s.kw, p.kw);
            ck_assert_float_eq(s.K2, p.K2);
        }
    }
}
END_TEST

static Suite *gains_suite(void)
{
    Suite *s = suite_create("marv_gains");
    TCase *tp = tcase_create("params");
    TCase *tr = tcase_create("readings");
    TCase *tc = tcase_create("condition");
    tcase_add_test(tp, test_defaults);
    tcase_add_test(tp, test_validation);
    tcase_add_test(tr, test_deg_abs_nominal);
    tcase_add_test(tr, test_rad_abs_nominal);
    tcase_add_test(tr, test_positive_sign);
    tcase_add_test(tr, test_compound);
    tcase_add_test(tr, test_divisor_and_extremes);
    tcase_add_test(tr, test_bounds_random);
    tcase_add_test(tc, test_condition);
    tcase_add_test(tc, test_fixed_method);
    tcase_add_test(tc, test_nonfinite_and_null);
    suite_add_tcase(s, tp);
    suite_add_tcase(s, tr);
    suite_add_tcase(s, tc);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(gains_suite());
    int failed;
    srunner_run_all(sr, CK_NORMAL);
    failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}
