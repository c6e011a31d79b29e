/* Unit tests of the supervisor: state machine, every guard, saturation, parameter checks. */
#include <check.h>
#include <math.h>
#include <stdlib.h>

#include "marv/marv_supervisor.h"

static marv_supervisor_params defaults(void)
{
    marv_supervisor_params p;
    marv_supervisor_default_params(&p);
    return p;
}

/* Healthy inputs at time `now`: two hitches at small angles, fresh samples. */
static marv_supervisor_inputs healthy(uint32_t now)
{
    marv_supervisor_inputs in;
    int i;
    in.n_trailers = 2;
    for (i = 0; i <= MARV_MAX_TRAILERS; ++i) {
        in.gamma[i] = 0.1f;
        in.gamma_dot[i] = 0.0f;
        in.hitch_residual[i] = 0.0f;
    }
    in.u0 = -0.3f;
    in.w0 = 0.2f;
    in.wheel_time_ms = now;
    in.hitch_time_ms = now;
    in.have_wheel = 1;
    in.have_hitch = 1;
    return in;
}

static marv_supervisor following(void)
{
    marv_supervisor s;
    marv_supervisor_params p = defaults();
    ck_assert_int_eq(marv_supervisor_init(&s, &p), MARV_OK);
    ck_assert_int_eq(marv_supervisor_start(&s), MARV_OK);
    return s;
}

START_TEST(test_state_machine)
{
    marv_supervisor s;
    marv_supervisor_params p = defaults();
    marv_supervisor_inputs in = healthy(1000u);
    ck_assert_int_eq(marv_supervisor_init(&s, &p), MARV_OK);
    ck_assert_int_eq(s.mode, MARV_MODE_IDLE);
    ck_assert(!marv_supervisor_enabled(&s));
    ck_assert_int_eq(marv_supervisor_start(&s), MARV_OK);
    ck_assert_int_eq(s.mode, MARV_MODE_FOLLOWING);
    ck_assert(marv_supervisor_enabled(&s) && marv_supervisor_following(&s));
    ck_assert_int_eq(marv_supervisor_start(&s), MARV_E_RANGE); /* only from IDLE */
    ck_assert_uint_eq(marv_supervisor_check(&s, 1000u, &in), 0u);
    ck_assert_int_eq(s.mode, MARV_MODE_FOLLOWING);

    marv_supervisor_request_stop(&s);
    ck_assert_int_eq(s.mode, MARV_MODE_STOPPING);
    ck_assert(marv_supervisor_enabled(&s) && !marv_supervisor_following(&s));
    /* still moving: stays in STOPPING */
    ck_assert_uint_eq(marv_supervisor_check(&s, 1100u, &in), 0u);
    ck_assert_int_eq(s.mode, MARV_MODE_STOPPING);
    /* standstill: DONE, disabled */
    in.u0 = 0.001f;
    in.w0 = -0.001f;
    in.wheel_time_ms = in.hitch_time_ms = 1200u;
    ck_assert_uint_eq(marv_supervisor_check(&s, 1200u, &in), 0u);
    ck_assert_int_eq(s.mode, MARV_MODE_DONE);
    ck_assert(!marv_supervisor_enabled(&s));
    marv_supervisor_reset(&s);
    ck_assert_int_eq(s.mode, MARV_MODE_IDLE);
}
END_TEST

START_TEST(test_jackknife_trips_and_latches)
{
    marv_supervisor s = following();
    marv_supervisor_inputs in = healthy(500u);
    in.gamma[2] = (float)(M_PI / 2.0); /* exactly at the 90 deg limit: "at or beyond" */
    ck_assert_uint_eq(marv_supervisor_check(&s, 500u, &in), MARV_FAULT_JACKKNIFE);
    ck_assert_int_eq(s.mode, MARV_MODE_FAULT);
    ck_assert(!marv_supervisor_enabled(&s));
    /* latched: healthy inputs do not clear it, a stop request does not change it */
    in = healthy(600u);
    ck_assert_uint_eq(marv_supervisor_check(&s, 600u, &in), 0u);
    marv_supervisor_request_stop(&s);
    ck_assert_int_eq(s.mode, MARV_MODE_FAULT);
    ck_assert_uint_eq(s.faults, MARV_FAULT_JACKKNIFE);
    marv_supervisor_reset(&s);
    ck_assert_uint_eq(s.faults, 0u);
    ck_assert_int_eq(s.mode, MARV_MODE_IDLE);
}
END_TEST

START_TEST(test_jackknife_negative_side)
{
    marv_supervisor s = following();
    marv_supervisor_inputs in = healthy(0u);
    in.gamma[1] = -1.6f; /* -91.7 deg */
    ck_assert_uint_eq(marv_supervisor_check(&s, 0u, &in), MARV_FAULT_JACKKNIFE);
}
END_TEST

START_TEST(test_jackknife_predicted)
{
    /* 80 deg and opening at 150 deg/s: 80 + 150*0.1 = 95 deg within the 0.1 s horizon. */
    marv_supervisor s = following();
    marv_supervisor_inputs in = healthy(0u);
    const float d = (float)(M_PI / 180.0);
    in.gamma[1] = 80.0f * d;
    in.gamma_dot[1] = 150.0f * d;
    ck_assert_uint_eq(marv_supervisor_check(&s, 0u, &in), MARV_FAULT_JACKKNIFE_PREDICTED);
    /* closing at the same rate is no danger */
    s = following();
    in.gamma_dot[1] = -150.0f * d;
    ck_assert_uint_eq(marv_supervisor_check(&s, 0u, &in), 0u);
    /* 80 deg opening at 50 deg/s reaches 85 deg: below the limit */
    in.gamma_dot[1] = 50.0f * d;
    ck_assert_uint_eq(marv_supervisor_check(&s, 0u, &in), 0u);
}
END_TEST

START_TEST(test_stale_inputs)
{
    /* timeout = 3 periods of 100 ms = 300 ms: 300 ms old is fine, 301 ms is stale */
    marv_supervisor s = following();
    marv_supervisor_inputs in = healthy(1000u);
    ck_assert_uint_eq(marv_supervisor_check(&s, 1300u, &in), 0u);
    ck_assert_uint_eq(marv_supervisor_check(&s, 1301u, &in),
                      MARV_FAULT_STALE_WHEEL | MARV_FAULT_STALE_HITCH);
    s = following();
    in = healthy(1000u);
    in.hitch_time_ms = 500u;
    ck_assert_uint_eq(marv_supervisor_check(&s, 1000u, &in), MARV_FAULT_STALE_HITCH);
    s = following();
    in = healthy(1000u);
    in.have_wheel = 0;
    ck_assert_uint_eq(marv_supervisor_check(&s, 1000u, &in), MARV_FAULT_STALE_WHEEL);
}
END_TEST

START_TEST(test_stale_across_clock_wrap)
{
    /* sample 50 ms before the uint32 wrap, now 100 ms after it: 150 ms old, not stale */
    marv_supervisor s = following();
    marv_supervisor_inputs in = healthy(0xFFFFFFFFu - 49u);
    ck_assert_uint_eq(marv_supervisor_check(&s, 100u, &in), 0u);
    ck_assert_uint_eq(marv_supervisor_check(&s, 300u, &in),
                      MARV_FAULT_STALE_WHEEL | MARV_FAULT_STALE_HITCH);
}
END_TEST

START_TEST(test_nonfinite_and_range)
{
    marv_supervisor s = following();
    marv_supervisor_inputs in = healthy(0u);
    in.gamma[2] = NAN;
    ck_assert_uint_eq(marv_supervisor_check(&s, 0u, &in), MARV_FAULT_NONFINITE);
    s = following();
    in = healthy(0u);
    in.u0 = INFINITY;
    ck_assert_uint_eq(marv_supervisor_check(&s, 0u, &in), MARV_FAULT_NONFINITE);
    s = following();
    in = healthy(0u);
    in.w0 = 7.0f; /* beyond 6 rad/s plausibility */
    ck_assert_uint_eq(marv_supervisor_check(&s, 0u, &in), MARV_FAULT_RANGE);
    s = following();
    in = healthy(0u);
    in.gamma[1] = 4.0f; /* not a wrapped angle */
    ck_assert_uint_eq(marv_supervisor_check(&s, 0u, &in), MARV_FAULT_RANGE);
    s = following();
    in = healthy(0u);
    in.n_trailers = 0;
    ck_assert_uint_eq(marv_supervisor_check(&s, 0u, &in), MARV_FAULT_RANGE);
    ck_assert_uint_eq(s.rejected, 1u);
}
END_TEST

START_TEST(test_hitch_residual)
{
    /* the default limit is 0.15 rad (8.6 deg): below passes, at it trips, either sign; the
     * fault latches like every other; 0 switches the check off */
    marv_supervisor s = following();
    marv_supervisor_params p = defaults();
    marv_supervisor_inputs in = healthy(0u);
    ck_assert_float_eq_tol(p.hitch_residual_rad, 0.15f, 1e-7f);
    in.hitch_residual[2] = 0.149f;
    ck_assert_uint_eq(marv_supervisor_check(&s, 0u, &in), 0u);
    in.hitch_residual[2] = -0.15f;
    ck_assert_uint_eq(marv_supervisor_check(&s, 0u, &in), MARV_FAULT_HITCH_IMPLAUSIBLE);
    ck_assert_int_eq(s.mode, MARV_MODE_FAULT);
    in = healthy(100u);
    ck_assert_uint_eq(marv_supervisor_check(&s, 100u, &in), 0u);
    ck_assert_uint_eq(s.faults, MARV_FAULT_HITCH_IMPLAUSIBLE);
    /* the hitches beyond n_trailers are not looked at */
    s = following();
    in = healthy(0u);
    in.hitch_residual[3] = 1.0f;
    ck_assert_uint_eq(marv_supervisor_check(&s, 0u, &in), 0u);
    /* a non-finite residual is a non-finite input */
    in.hitch_residual[1] = NAN;
    ck_assert_uint_eq(marv_supervisor_check(&s, 0u, &in), MARV_FAULT_NONFINITE);
    /* off */
    p.hitch_residual_rad = 0.0f;
    ck_assert_int_eq(marv_supervisor_init(&s, &p), MARV_OK);
    ck_assert_int_eq(marv_supervisor_start(&s), MARV_OK);
    in = healthy(0u);
    in.hitch_residual[1] = 3.0f;
    ck_assert_uint_eq(marv_supervisor_check(&s, 0u, &in), 0u);
    /* the fault bits latched by the node do not collide with the guards' */
    ck_assert_uint_eq(MARV_FAULT_HITCH_IMPLAUSIBLE & (MARV_FAULT_DRIVE_TIMEOUT |
                                                      MARV_FAULT_INTERRUPTED), 0u);
    ck_assert_uint_lt(MARV_FAULT_HITCH_IMPLAUSIBLE, 0x8000u); /* CTRL_STATUS1 carries bits 0..14 */
}
END_TEST

START_TEST(test_saturation_keeps_curvature)
{
    marv_supervisor s = following();
    float u = -1.5f, w = 0.6f; /* curvature -0.4 1/m; u is 2x over the 0.75 limit */
    ck_assert_int_eq(marv_supervisor_saturate(&s, &u, &w), 1);
    ck_assert_float_eq_tol(u, -0.75f, 1e-6f);
    ck_assert_float_eq_tol(w, 0.3f, 1e-6f);
    ck_assert_float_eq_tol(w / u, 0.6f / -1.5f, 1e-6f);

    /* w over its limit (100 deg/s = 1.74533 rad/s): w = 3.4907 -> factor 0.5 */
    u = 0.4f;
    w = (float)(200.0 * M_PI / 180.0);
    ck_assert_int_eq(marv_supervisor_saturate(&s, &u, &w), 1);
    ck_assert_float_eq_tol(w, (float)(100.0 * M_PI / 180.0), 1e-5f);
    ck_assert_float_eq_tol(u, 0.2f, 1e-6f);

    /* within limits: untouched */
    u = 0.5f;
    w = 1.0f;
    ck_assert_int_eq(marv_supervisor_saturate(&s, &u, &w), 0);
    ck_assert_float_eq(u, 0.5f);
    ck_assert_float_eq(w, 1.0f);

    /* non-finite: zero command */
    u = NAN;
    w = 1.0f;
    ck_assert_int_eq(marv_supervisor_saturate(&s, &u, &w), 1);
    ck_assert_float_eq(u, 0.0f);
    ck_assert_float_eq(w, 0.0f);
}
END_TEST

START_TEST(test_saturation_off)
{
    marv_supervisor s;
    marv_supervisor_params p = defaults();
    float u = -1.5f, w = 3.0f;
    p.saturation = MARV_SAT_OFF;
    ck_assert_int_eq(marv_supervisor_init(&s, &p), MARV_OK);
    ck_assert_int_eq(marv_supervisor_saturate(&s, &u, &w), 0);
    ck_assert_float_eq(u, -1.5f);
    ck_assert_float_eq(w, 3.0f);
    /* beyond the plausibility limits (2 m/s, 6 rad/s) each component is clamped on its own */
    u = -50.0f;
    w = 7.0f;
    ck_assert_int_eq(marv_supervisor_saturate(&s, &u, &w), 1);
    ck_assert_float_eq(u, -2.0f);
    ck_assert_float_eq(w, 6.0f);
}
END_TEST

START_TEST(test_stop_before_start_is_done)
{
    marv_supervisor s;
    marv_supervisor_params p = defaults();
    ck_assert_int_eq(marv_supervisor_init(&s, &p), MARV_OK);
    marv_supervisor_request_stop(&s);
    ck_assert_int_eq(s.mode, MARV_MODE_DONE);
    ck_assert(!marv_supervisor_enabled(&s));
}
END_TEST

START_TEST(test_invalid_params)
{
    marv_supervisor s;
    marv_supervisor_params p;
    p = defaults(); p.jackknife_limit_rad = 0.0f;
    ck_assert_int_eq(marv_supervisor_init(&s, &p), MARV_SUP_E_JACKKNIFE_LIMIT);
    p = defaults(); p.jackknife_limit_rad = 3.5f;
    ck_assert_int_eq(marv_supervisor_init(&s, &p), MARV_SUP_E_JACKKNIFE_LIMIT);
    p = defaults(); p.jackknife_limit_rad = NAN;
    ck_assert_int_eq(marv_supervisor_init(&s, &p), MARV_SUP_E_JACKKNIFE_LIMIT);
    p = defaults(); p.predict_horizon_s = -0.1f;
    ck_assert_int_eq(marv_supervisor_init(&s, &p), MARV_SUP_E_HORIZON);
    p = defaults(); p.period_ms = 0u;
    ck_assert_int_eq(marv_supervisor_init(&s, &p), MARV_SUP_E_PERIOD);
    p = defaults(); p.stale_periods = 0u;
    ck_assert_int_eq(marv_supervisor_init(&s, &p), MARV_SUP_E_STALE);
    p = defaults(); p.stale_periods = 0x7FFFFFFFu / 100u + 1u; /* 100 ms x this >= 2^31 ms */
    ck_assert_int_eq(marv_supervisor_init(&s, &p), MARV_SUP_E_STALE);
    p = defaults(); p.saturation = (marv_saturation_mode)7;
    ck_assert_int_eq(marv_supervisor_init(&s, &p), MARV_SUP_E_SATURATION);
    p = defaults(); p.u_max_mps = -1.0f;
    ck_assert_int_eq(marv_supervisor_init(&s, &p), MARV_SUP_E_U_MAX);
    p = defaults(); p.w_max_rps = INFINITY;
    ck_assert_int_eq(marv_supervisor_init(&s, &p), MARV_SUP_E_W_MAX);
    p = defaults(); p.u_plausible_mps = 0.0f;
    ck_assert_int_eq(marv_supervisor_init(&s, &p), MARV_SUP_E_PLAUSIBLE);
    p = defaults(); p.w_standstill_rps = 0.0f;
    ck_assert_int_eq(marv_supervisor_init(&s, &p), MARV_SUP_E_STANDSTILL);
    p = defaults(); p.hitch_residual_rad = -0.1f;
    ck_assert_int_eq(marv_supervisor_init(&s, &p), MARV_SUP_E_RESIDUAL);
    p = defaults(); p.hitch_residual_rad = NAN;
    ck_assert_int_eq(marv_supervisor_init(&s, &p), MARV_SUP_E_RESIDUAL);
    ck_assert_int_eq(marv_supervisor_init(NULL, &p), MARV_E_NULL);
    ck_assert_int_eq(marv_supervisor_init(&s, NULL), MARV_E_NULL);
}
END_TEST

START_TEST(test_sample_newer_than_now_is_fresh)
{
    /* a frame stamped 3 ms after the step's clock was read is not 49 days old */
    marv_supervisor s = following();
    marv_supervisor_inputs in = healthy(1003u);
    ck_assert_uint_eq(marv_elapsed_ms(1000u, 1003u), 0u);
    ck_assert_uint_eq(marv_elapsed_ms(5u, 0xFFFFFFFBu), 10u); /* across the wrap */
    ck_assert_uint_eq(marv_supervisor_check(&s, 1000u, &in), 0u);
}
END_TEST

static Suite *supervisor_suite(void)
{
    Suite *su = suite_create("supervisor");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, test_state_machine);
    tcase_add_test(tc, test_jackknife_trips_and_latches);
    tcase_add_test(tc, test_jackknife_negative_side);
    tcase_add_test(tc, test_jackknife_predicted);
    tcase_add_test(tc, test_stale_inputs);
    tcase_add_test(tc, test_stale_across_clock_wrap);
    tcase_add_test(tc, test_sample_newer_than_now_is_fresh);
    tcase_add_test(tc, test_nonfinite_and_range);
    tcase_add_test(tc, test_hitch_residual);
    tcase_add_test(tc, test_saturation_keeps_curvature);
    tcase_add_test(tc, test_saturation_off);
    tcase_add_test(tc, test_stop_before_start_is_done);
    tcase_add_test(tc, test_invalid_params);
    suite_add_tcase(su, tc);
    return su;
}

int main(void)
{
    SRunner *sr = srunner_create(supervisor_suite());
    int failed;
    srunner_run_all(sr, CK_NORMAL);
    failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}
