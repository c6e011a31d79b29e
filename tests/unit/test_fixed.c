/* Unit tests of the fixed-point build of the core (MARV_FIXED=1, built only in the fixed
 * tree: the `fixed` preset, UBSan aborting on any signed overflow). The scalar's operations of
 * marv_math.h on Q16.16 (literals, conversions, saturation, rounding, wrapping, guards) and
 * the kinematic law of the fixed core against the paper's equations (16)-(19) computed in
 * double precision from the same inputs. The whole controller in fixed point is compared with
 * the float one closed loop by tests/python/test_fixed.py. */
#include <check.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>

#include "marv/marv_kinematic.h"
#include "marv/marv_math.h"
#include "test_util.h"

#if !MARV_FIXED
#error "test_fixed.c is the fixed-point tree's test (MARV_FIXED=1)"
#endif

#define LSB (1.0 / 65536.0)
#define QMAX (32767.0 + 65535.0 / 65536.0)

static double d(marv_real x) { return marv_to_double(x); }
static marv_real r(double x) { return marv_from_double(x); }

START_TEST(test_literals_and_conversions)
{
    ck_assert_int_eq(MARV_R(0.35).q, 22938); /* 0.35 * 65536 = 22937.6 */
    ck_assert_int_eq(MARV_R(-0.35).q, -22938);
    ck_assert_int_eq(MARV_R(1.0).q, 65536);
    ck_assert(fabs(d(MARV_PI) - M_PI) <= 0.5 * LSB);
    ck_assert_int_eq(MARV_PI.q, MARV_Q16_PI);
    ck_assert_int_eq(MARV_TWO_PI.q, MARV_Q16_TWO_PI);
    /* from_int saturates beyond +-32767 */
    ck_assert_int_eq(marv_from_int(32767).q, 32767 * 65536);
    ck_assert_int_eq(marv_from_int(40000).q, MARV_Q16_MAX);
    ck_assert_int_eq(marv_from_int(-40000).q, MARV_Q16_MIN);
    /* from_double rounds to nearest, saturates, and maps NaN to 0 */
    ck_assert_int_eq(r(1e9).q, MARV_Q16_MAX);
    ck_assert_int_eq(r(-1e9).q, MARV_Q16_MIN);
    ck_assert_int_eq(r(NAN).q, 0);
    ck_assert_int_eq(r(INFINITY).q, MARV_Q16_MAX);
    ck_assert_int_eq(marv_from_float(0.35f).q, 22938);
    ck_assert_int_eq(marv_from_float(NAN).q, 0);
    lcg_seed(3u);
    {
        int i;
        double worst = 0.0;
        for (i = 0; i < 100000; ++i) {
            const double x = lcg_range(-30000.0, 30000.0);
            const double e = fabs(d(r(x)) - x);
            worst = e > worst ? e : worst;
        }
        ck_assert(worst <= 0.5 * LSB + 1e-12);
    }
}
END_TEST

START_TEST(test_arithmetic_saturates)
{
    const marv_real big = MARV_R(300.0);
    ck_assert_int_eq(marv_mul(big, big).q, MARV_Q16_MAX);
    ck_assert_int_eq(marv_mul(big, marv_neg(big)).q, MARV_Q16_MIN);
    ck_assert_int_eq(marv_add(marv_rq(MARV_Q16_MAX), MARV_R(1.0)).q, MARV_Q16_MAX);
    ck_assert_int_eq(marv_sub(marv_rq(MARV_Q16_MIN), MARV_R(1.0)).q, MARV_Q16_MIN);
    ck_assert_int_eq(marv_neg(marv_rq(INT32_MIN)).q, MARV_Q16_MAX);
    ck_assert_int_eq(marv_fabs(marv_rq(INT32_MIN)).q, MARV_Q16_MAX);
    /* exact where representable, rounded to nearest otherwise */
    ck_assert_int_eq(marv_mul(MARV_R(1.5), MARV_R(-2.0)).q, MARV_R(-3.0).q);
    ck_assert(fabs(d(marv_mul(MARV_R(0.1), MARV_R(0.1))) - 0.1 * 0.1) <= 1.5 * LSB);
    ck_assert(marv_lt(MARV_R(-1.0), MARV_R(1.0)) && !marv_lt(MARV_R(1.0), MARV_R(1.0)));
    ck_assert(marv_le(MARV_R(1.0), MARV_R(1.0)) && marv_ge(MARV_R(1.0), MARV_R(1.0)));
    ck_assert(marv_gt(MARV_R(2.0), MARV_R(1.0)) && marv_ne(MARV_R(2.0), MARV_R(1.0)));
    ck_assert(marv_eq(marv_min(MARV_R(2.0), MARV_R(-1.0)), MARV_R(-1.0)));
    ck_assert(marv_eq(marv_max(MARV_R(2.0), MARV_R(-1.0)), MARV_R(2.0)));
    ck_assert(marv_eq(marv_clamp(MARV_R(5.0), MARV_R(-1.0), MARV_R(2.0)), MARV_R(2.0)));
    ck_assert(marv_eq(marv_clamp(MARV_R(-5.0), MARV_R(-1.0), MARV_R(2.0)), MARV_R(-1.0)));
}
END_TEST

START_TEST(test_division_guard)
{
    ck_assert(marv_eq(marv_div(MARV_R(1.0), MARV_R(0.0), MARV_R(7.0)), MARV_R(7.0)));
    ck_assert(fabs(d(marv_div(MARV_R(1.0), MARV_R(3.0), MARV_R(0.0))) - 1.0 / 3.0) <= 0.5 * LSB);
    ck_assert_int_eq(marv_div(MARV_R(1000.0), marv_rq(1), MARV_R(0.0)).q, MARV_Q16_MAX);
    ck_assert_int_eq(marv_div(MARV_R(-1000.0), marv_rq(1), MARV_R(0.0)).q, MARV_Q16_MIN);
    ck_assert_int_eq(MARV_EPS.q, 1);
}
END_TEST

START_TEST(test_rounding_and_truncation)
{
    ck_assert_int_eq(marv_round_sat_i32(MARV_R(2.5), -100, 100), 3);
    ck_assert_int_eq(marv_round_sat_i32(MARV_R(-2.5), -100, 100), -3);
    ck_assert_int_eq(marv_round_sat_i32(MARV_R(2.49998), -100, 100), 2);
    ck_assert_int_eq(marv_round_sat_i32(MARV_R(1000.0), -100, 100), 100);
    ck_assert_int_eq(marv_round_sat_i32(MARV_R(-1000.0), -100, 100), -100);
    ck_assert_int_eq(marv_trunc_i32(MARV_R(-2.75)), -2);
    ck_assert_int_eq(marv_trunc_i32(MARV_R(2.75)), 2);
    ck_assert(marv_eq(marv_floor(MARV_R(-2.5)), MARV_R(-3.0)));
    ck_assert(marv_eq(marv_floor(MARV_R(2.5)), MARV_R(2.0)));
    ck_assert(marv_eq(marv_floor(MARV_R(-3.0)), MARV_R(-3.0)));
}
END_TEST

/* (-pi, pi], and the same angle: within a few LSB for angles of a few turns (each turn folded
 * with 2 pi rounded to Q16.16: 0.16 LSB per turn). */
START_TEST(test_wrap_angle)
{
    int i;
    double worst = 0.0;
    ck_assert(marv_eq(marv_wrap_angle(marv_neg(MARV_PI)), MARV_PI));
    ck_assert(marv_eq(marv_wrap_angle(MARV_PI), MARV_PI));
    ck_assert(marv_eq(marv_wrap_angle(MARV_R(0.5)), MARV_R(0.5)));
    lcg_seed(11u);
    for (i = 0; i < 100000; ++i) {
        const double a = lcg_range(-20.0, 20.0);
        const marv_real w = marv_wrap_angle(r(a));
        const double ref = d(r(a)) - 2.0 * M_PI * floor((d(r(a)) + M_PI) / (2.0 * M_PI));
        double e = fabs(d(w) - ref);
        ck_assert(marv_gt(w, marv_neg(MARV_PI)) && marv_le(w, MARV_PI));
        if (e > M_PI) {
            e = fabs(e - 2.0 * M_PI); /* the two ends of the interval are the same angle */
        }
        worst = e > worst ? e : worst;
    }
    printf("wrap_angle on [-20, 20] rad: max error %.3g rad (%.2f LSB)\n", worst, worst / LSB);
    ck_assert(worst <= 2.0 * LSB);
}
END_TEST

/* The fixed core's kinematic law against eqs. (16)-(19) in double from the same inputs. */
START_TEST(test_kinematic_law_against_double)
{
    marv_kin_params p;
    int i;
    double worst_u = 0.0;
    double worst_w = 0.0;
    ck_assert_int_eq(marv_kin_default_params(&p), MARV_OK);
    lcg_seed(5u);
    for (i = 0; i < 20000; ++i) {
        marv_kin_input in;
        marv_kin_output out;
        const double K1 = d(p.K1), K2 = d(p.K2), b = d(p.b), al = d(p.alpha);
        double vx, vy, vpsi, u, xc, yc, psi, xd, yd, xdd, ydd;
        in.xc = r(lcg_range(-3.0, 3.0));
        in.yc = r(lcg_range(-3.0, 3.0));
        in.psi_N = r(lcg_range(-3.1, 3.1));
        in.xd = r(lcg_range(-3.0, 3.0));
        in.yd = r(lcg_range(-3.0, 3.0));
        in.xd_dot = r(lcg_range(-0.5, 0.5));
        in.yd_dot = r(lcg_range(-0.5, 0.5));
        ck_assert_int_eq(marv_kin_law(&p, &in, &out), MARV_OK);
        xc = d(in.xc), yc = d(in.yc), psi = d(in.psi_N), xd = d(in.xd), yd = d(in.yd);
        xdd = d(in.xd_dot), ydd = d(in.yd_dot);
        vx = xdd + K1 * tanh(K2 * (xd - xc));
        vy = ydd + K1 * tanh(K2 * (yd - yc));
        vpsi = (-vx * sin(psi) + vy * cos(psi)) / (b * cos(al));
        u = vx * cos(psi) + vy * sin(psi) + vpsi * b * sin(al);
        worst_u = fmax(worst_u, fabs(d(out.u_N_ref) - u));
        worst_w = fmax(worst_w, fabs(d(out.w_N_ref) - vpsi));
    }
    printf("kinematic law, fixed vs double: max |du| %.3g m/s, max |dw| %.3g rad/s\n", worst_u,
           worst_w);
    /* a handful of LSB in u; w = (...) / (b cos alpha) with b = 0.2 amplifies them 5 times */
    ck_assert(worst_u <= 1e-4);
    ck_assert(worst_w <= 5e-4);
}
END_TEST

static Suite *suite(void)
{
    Suite *s = suite_create("fixed");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, test_literals_and_conversions);
    tcase_add_test(tc, test_arithmetic_saturates);
    tcase_add_test(tc, test_division_guard);
    tcase_add_test(tc, test_rounding_and_truncation);
    tcase_add_test(tc, test_wrap_angle);
    tcase_add_test(tc, test_kinematic_law_against_double);
    suite_add_tcase(s, tc);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(suite());
    int failed;
    srunner_run_all(sr, CK_NORMAL);
    failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed == 0 ? 0 : 1;
}
