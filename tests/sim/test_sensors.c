/* Simulated encoders: tick counts over known distances, counter wrap-around, hitch count
 * mapping, seeded noise determinism, the PRNG against its published reference output. */
#include <check.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>

#include "marv_sim/plant.h"
#include "marv_sim/rng.h"
#include "marv_sim/sensors.h"

#define DEG (MARV_SIM_PI / 180.0)

static void make_plant(marv_sim_plant *pl)
{
    marv_sim_plant_params p;
    marv_sim_plant_params_default(&p);
    p.u_limit_enabled = 0;
    p.w_limit_enabled = 0;
    ck_assert_int_eq(marv_sim_plant_init(pl, &p), 0);
}

START_TEST(test_defaults)
{
    marv_sim_sensor_params p;
    marv_sim_sensor_params_default(&p);
    ck_assert_int_eq(p.mode, MARV_SIM_SENSORS_IDEAL);
    ck_assert_uint_eq(p.wheel_ticks_per_rev, 500u * 4u * 383u / 10u); /* 76600 */
    ck_assert_uint_eq(p.hitch_counts_per_rev, 4096u);
    ck_assert_double_eq(p.hitch_noise_std, 0.0);
    ck_assert_int_eq(marv_sim_sensor_params_validate(&p), 0);
    p.wheel_ticks_per_rev = 0;
    ck_assert_int_eq(marv_sim_sensor_params_validate(&p), MARV_SIM_E_WHEEL_TICKS);
    marv_sim_sensor_params_default(&p);
    p.hitch_counts_per_rev = 1;
    ck_assert_int_eq(marv_sim_sensor_params_validate(&p), MARV_SIM_E_HITCH_RES);
    marv_sim_sensor_params_default(&p);
    p.hitch_noise_std = -1.0;
    ck_assert_int_eq(marv_sim_sensor_params_validate(&p), MARV_SIM_E_HITCH_NOISE);
    marv_sim_sensor_params_default(&p);
    p.hitch_offset[1] = NAN;
    ck_assert_int_eq(marv_sim_sensor_params_validate(&p), MARV_SIM_E_HITCH_OFFSET);
    marv_sim_sensor_params_default(&p);
    p.mode = (marv_sim_sensor_mode)7;
    ck_assert_int_eq(marv_sim_sensor_params_validate(&p), MARV_SIM_E_SENSOR_MODE);
}
END_TEST

/* Pure function: one wheel revolution is 2 pi r of travel and 76600 ticks. */
START_TEST(test_tick_function)
{
    const double r = 0.0975, circ = 2.0 * MARV_SIM_PI * 0.0975;
    ck_assert_uint_eq(marv_sim_wheel_ticks(0.0, r, 76600u, 0u), 0u);
    ck_assert_uint_eq(marv_sim_wheel_ticks(circ * 1.0000001, r, 76600u, 0u), 76600u);
    ck_assert_uint_eq(marv_sim_wheel_ticks(circ * 10.0000001, r, 76600u, 0u), 766000u);
    ck_assert_uint_eq(marv_sim_wheel_ticks(circ * 0.5, r, 76600u, 0u), 38300u);
    /* 1 m = 1 / 0.61261056745 rev = 125038.6... ticks -> 125038 */
    ck_assert_uint_eq(marv_sim_wheel_ticks(1.0, r, 76600u, 0u), 125038u);
    /* backwards: one tick back from 0 wraps to 2^32 - 1 */
    ck_assert_uint_eq(marv_sim_wheel_ticks(-1e-9, r, 76600u, 0u), 4294967295u);
    ck_assert_uint_eq(marv_sim_wheel_ticks(-circ * 1.0000001, r, 76600u, 0u),
                      4294967296u - 76601u);
    ck_assert_uint_eq(marv_sim_wheel_ticks(0.0, r, 76600u, 123u), 123u);
}
END_TEST

START_TEST(test_ticks_delta_wraps)
{
    ck_assert_int_eq(marv_sim_ticks_delta(5u, 3u), 2);
    ck_assert_int_eq(marv_sim_ticks_delta(3u, 5u), -2);
    ck_assert_int_eq(marv_sim_ticks_delta(10u, 4294967286u), 20);
    ck_assert_int_eq(marv_sim_ticks_delta(4294967286u, 10u), -20);
    ck_assert_int_eq(marv_sim_ticks_delta(0x80000000u, 0u), INT32_MIN);
    ck_assert_int_eq(marv_sim_ticks_delta(0x7FFFFFFFu, 0u), INT32_MAX);
    ck_assert_double_eq_tol(marv_sim_ticks_to_metres(76600, 0.0975, 76600u),
                            2.0 * MARV_SIM_PI * 0.0975, 1e-15);
}
END_TEST

/* Driving the plant straight for a known distance: both wheels count distance / (2 pi r). */
START_TEST(test_ticks_straight_drive)
{
    marv_sim_plant pl;
    marv_sim_sensors s;
    marv_sim_sensor_params sp;
    marv_sim_measurement m;
    double dist, expect;
    int k;
    make_plant(&pl);
    marv_sim_sensor_params_default(&sp);
    sp.mode = MARV_SIM_SENSORS_ENCODERS;
    ck_assert_int_eq(marv_sim_sensors_init(&s, &sp), 0);
    for (k = 0; k < 100; ++k) {
        ck_assert_int_eq(marv_sim_plant_step(&pl, 0.4, 0.0, 0.1), 0);
    }
    ck_assert_int_eq(marv_sim_sensors_sample(&s, &pl, &m), 0);
    ck_assert_int_eq(m.ideal_valid, 0);
    dist = pl.s.x0; /* straight along +x from the origin */
    ck_assert_double_gt(dist, 3.0);
    expect = dist / (2.0 * MARV_SIM_PI * 0.0975) * 76600.0;
    ck_assert_uint_eq(m.wheel_ticks[0], m.wheel_ticks[1]);
    ck_assert_double_le(fabs((double)m.wheel_ticks[0] - expect), 1.0);
}
END_TEST

/* Turning on the spot by one full turn: each wheel travels pi * track, so
 * ticks = +-track / (2 r) * 76600 = +-0.33 / 0.195 * 76600 = +-129630.77. */
START_TEST(test_ticks_spin_in_place)
{
    marv_sim_plant pl;
    marv_sim_plant_state st = {0};
    marv_sim_sensors s;
    marv_sim_sensor_params sp;
    marv_sim_measurement m;
    make_plant(&pl);
    st.wheel_travel[0] = -MARV_SIM_PI * 0.33;
    st.wheel_travel[1] = MARV_SIM_PI * 0.33;
    st.psi0 = 2.0 * MARV_SIM_PI;
    ck_assert_int_eq(marv_sim_plant_set_state(&pl, &st, 0.0), 0);
    marv_sim_sensor_params_default(&sp);
    sp.mode = MARV_SIM_SENSORS_ENCODERS;
    sp.initial_ticks[0] = 1000000u;
    sp.initial_ticks[1] = 1000000u;
    ck_assert_int_eq(marv_sim_sensors_init(&s, &sp), 0);
    ck_assert_int_eq(marv_sim_sensors_sample(&s, &pl, &m), 0);
    ck_assert_int_eq(marv_sim_ticks_delta(m.wheel_ticks[1], 1000000u), 129630);
    ck_assert_int_eq(marv_sim_ticks_delta(m.wheel_ticks[0], 1000000u), -129631);
    /* And the plant integrates exactly that when spinning: w0 constant, u0 = 0. */
}
END_TEST

/* The counter wraps through 2^32 while the robot drives forward. */
START_TEST(test_ticks_counter_wraps)
{
    marv_sim_plant pl;
    marv_sim_sensors s;
    marv_sim_sensor_params sp;
    marv_sim_measurement m0, m1;
    int k;
    make_plant(&pl);
    marv_sim_sensor_params_default(&sp);
    sp.mode = MARV_SIM_SENSORS_ENCODERS;
    sp.initial_ticks[0] = 4294967295u - 50000u;
    sp.initial_ticks[1] = 4294967295u - 50000u;
    ck_assert_int_eq(marv_sim_sensors_init(&s, &sp), 0);
    ck_assert_int_eq(marv_sim_sensors_sample(&s, &pl, &m0), 0);
    for (k = 0; k < 20; ++k) {
        ck_assert_int_eq(marv_sim_plant_step(&pl, 0.5, 0.0, 0.1), 0);
    }
    ck_assert_int_eq(marv_sim_sensors_sample(&s, &pl, &m1), 0);
    ck_assert_uint_lt(m1.wheel_ticks[0], 100000u); /* wrapped past zero */
    {
        int32_t d = marv_sim_ticks_delta(m1.wheel_ticks[0], m0.wheel_ticks[0]);
        double metres = marv_sim_ticks_to_metres(d, 0.0975, 76600u);
        ck_assert_int_gt(d, 50000);
        ck_assert_double_eq_tol(metres, pl.s.wheel_travel[0], 2.0 * MARV_SIM_PI * 0.0975 / 76600.0);
    }
}
END_TEST

START_TEST(test_hitch_count_mapping)
{
    const uint32_t R = 4096u;
    ck_assert_uint_eq(marv_sim_hitch_count(0.0, 0.0, R, 0.0), 0u);
    ck_assert_uint_eq(marv_sim_hitch_count(90.0 * DEG, 0.0, R, 0.0), 1024u);
    ck_assert_uint_eq(marv_sim_hitch_count(-90.0 * DEG, 0.0, R, 0.0), 3072u);
    ck_assert_uint_eq(marv_sim_hitch_count(180.0 * DEG, 0.0, R, 0.0), 2048u);
    ck_assert_uint_eq(marv_sim_hitch_count(-180.0 * DEG, 0.0, R, 0.0), 2048u);
    ck_assert_uint_eq(marv_sim_hitch_count(360.0 * DEG, 0.0, R, 0.0), 0u);
    /* one count = 360/4096 deg = 0.087890625 deg */
    ck_assert_uint_eq(marv_sim_hitch_count(-0.087890625 * DEG, 0.0, R, 0.0), 4095u);
    ck_assert_uint_eq(marv_sim_hitch_count(0.087890625 * DEG, 0.0, R, 0.0), 1u);
    /* rounding to the nearest count */
    ck_assert_uint_eq(marv_sim_hitch_count(0.04 * DEG, 0.0, R, 0.0), 0u);
    ck_assert_uint_eq(marv_sim_hitch_count(0.05 * DEG, 0.0, R, 0.0), 1u);
    ck_assert_uint_eq(marv_sim_hitch_count(-0.04 * DEG, 0.0, R, 0.0), 0u);
    ck_assert_uint_eq(marv_sim_hitch_count(-0.05 * DEG, 0.0, R, 0.0), 4095u);
    /* mounting offset of +45 deg: gamma 0 reads 512 */
    ck_assert_uint_eq(marv_sim_hitch_count(0.0, 45.0 * DEG, R, 0.0), 512u);
    ck_assert_uint_eq(marv_sim_hitch_count(-45.0 * DEG, 45.0 * DEG, R, 0.0), 0u);
    /* noise is added in counts before rounding */
    ck_assert_uint_eq(marv_sim_hitch_count(0.0, 0.0, R, 2.6), 3u);
    ck_assert_uint_eq(marv_sim_hitch_count(0.0, 0.0, R, -2.6), 4093u);
    /* other resolution: 14 bit */
    ck_assert_uint_eq(marv_sim_hitch_count(90.0 * DEG, 0.0, 16384u, 0.0), 4096u);
    /* decode */
    ck_assert_double_eq_tol(marv_sim_hitch_decode(1024u, 0.0, R), 90.0 * DEG, 1e-15);
    ck_assert_double_eq_tol(marv_sim_hitch_decode(3072u, 0.0, R), -90.0 * DEG, 1e-15);
    ck_assert_double_eq_tol(marv_sim_hitch_decode(2048u, 0.0, R), 180.0 * DEG, 1e-15);
    ck_assert_double_eq_tol(marv_sim_hitch_decode(512u, 45.0 * DEG, R), 0.0, 1e-15);
    {
        double g;
        for (g = -179.0; g < 180.0; g += 7.3) {
            uint32_t c = marv_sim_hitch_count(g * DEG, 10.0 * DEG, R, 0.0);
            ck_assert_double_le(fabs(marv_sim_hitch_decode(c, 10.0 * DEG, R) - g * DEG),
                                0.5 * 2.0 * MARV_SIM_PI / 4096.0 + 1e-12);
        }
    }
}
END_TEST

START_TEST(test_sample_hitch_counts_and_ideal)
{
    marv_sim_plant pl;
    marv_sim_sensors s;
    marv_sim_sensor_params sp;
    marv_sim_measurement m;
    double g[MARV_SIM_MAX_ELEMENTS] = {0.0, 45.0 * DEG, -30.0 * DEG};
    make_plant(&pl);
    ck_assert_int_eq(marv_sim_plant_set_from_control_point(&pl, 1.0, 2.0, 0.5, g), 0);
    marv_sim_sensor_params_default(&sp);
    ck_assert_int_eq(marv_sim_sensors_init(&s, &sp), 0);
    ck_assert_int_eq(marv_sim_sensors_sample(&s, &pl, &m), 0);
    ck_assert_int_eq(m.ideal_valid, 1);
    ck_assert_double_eq_tol(m.ideal.xc, 1.0, 1e-12);
    ck_assert_double_eq_tol(m.ideal.yc, 2.0, 1e-12);
    ck_assert_double_eq_tol(m.ideal.psi[2], 0.5, 1e-12);
    ck_assert_double_eq(m.ideal.gamma[1], 45.0 * DEG);
    ck_assert_uint_eq(m.hitch_count[1], 512u);
    ck_assert_uint_eq(m.hitch_count[2], 4096u - 341u); /* -30 deg = -341.33 counts */
}
END_TEST

/* An encoder that counts the other way (hitch_sign -1) reads -gamma: 45 deg -> -512 counts =
 * 3584; with a 90 deg mounting offset -30 deg reads 1024 + 341.33 -> 1365. */
START_TEST(test_sample_hitch_sign)
{
    marv_sim_plant pl;
    marv_sim_sensors s;
    marv_sim_sensor_params sp;
    marv_sim_measurement m;
    double g[MARV_SIM_MAX_ELEMENTS] = {0.0, 45.0 * DEG, -30.0 * DEG};
    make_plant(&pl);
    ck_assert_int_eq(marv_sim_plant_set_from_control_point(&pl, 1.0, 2.0, 0.5, g), 0);
    marv_sim_sensor_params_default(&sp);
    ck_assert_int_eq(sp.hitch_sign[1], 1);
    ck_assert_int_eq(sp.hitch_sign[2], 1);
    sp.mode = MARV_SIM_SENSORS_ENCODERS;
    sp.hitch_sign[1] = -1;
    sp.hitch_sign[2] = -1;
    sp.hitch_offset[2] = 90.0 * DEG;
    ck_assert_int_eq(marv_sim_sensors_init(&s, &sp), 0);
    ck_assert_int_eq(marv_sim_sensors_sample(&s, &pl, &m), 0);
    ck_assert_uint_eq(m.hitch_count[1], 4096u - 512u);
    ck_assert_uint_eq(m.hitch_count[2], 1365u);
    sp.hitch_sign[2] = 0;
    ck_assert_int_eq(marv_sim_sensor_params_validate(&sp), MARV_SIM_E_HITCH_SIGN);
    sp.hitch_sign[2] = 2;
    ck_assert_int_eq(marv_sim_sensors_init(&s, &sp), MARV_SIM_E_HITCH_SIGN);
}
END_TEST

/* splitmix64 reference: seed 1234567 gives 6457827717110365317, 3203168211198807973, ... */
START_TEST(test_rng_reference)
{
    marv_sim_rng r;
    marv_sim_rng_seed(&r, 1234567u);
    ck_assert_uint_eq(marv_sim_rng_next(&r), UINT64_C(6457827717110365317));
    ck_assert_uint_eq(marv_sim_rng_next(&r), UINT64_C(3203168211198807973));
    ck_assert_uint_eq(marv_sim_rng_next(&r), UINT64_C(9817491932198370423));
    ck_assert_uint_eq(marv_sim_rng_next(&r), UINT64_C(4593380528125082431));
    ck_assert_uint_eq(marv_sim_rng_next(&r), UINT64_C(16408922859458223821));
}
END_TEST

START_TEST(test_rng_normal_moments)
{
    marv_sim_rng r;
    double sum = 0.0, sum2 = 0.0;
    int k, n = 200000;
    marv_sim_rng_seed(&r, 42u);
    for (k = 0; k < n; ++k) {
        double x = marv_sim_rng_normal(&r);
        sum += x;
        sum2 += x * x;
    }
    ck_assert_double_eq_tol(sum / n, 0.0, 0.01);
    ck_assert_double_eq_tol(sum2 / n, 1.0, 0.01);
    for (k = 0; k < 1000; ++k) {
        double u = marv_sim_rng_uniform(&r);
        ck_assert(u >= 0.0 && u < 1.0);
    }
}
END_TEST

static void noisy_counts(uint64_t seed, double std_counts, uint32_t *out, int n)
{
    marv_sim_plant pl;
    marv_sim_sensors s;
    marv_sim_sensor_params sp;
    marv_sim_measurement m;
    int k;
    make_plant(&pl);
    marv_sim_sensor_params_default(&sp);
    sp.mode = MARV_SIM_SENSORS_ENCODERS;
    sp.hitch_noise_std = std_counts;
    sp.seed = seed;
    ck_assert_int_eq(marv_sim_sensors_init(&s, &sp), 0);
    for (k = 0; k < n; ++k) {
        ck_assert_int_eq(marv_sim_sensors_sample(&s, &pl, &m), 0);
        out[k] = m.hitch_count[1];
    }
}

START_TEST(test_hitch_noise_seeded)
{
    enum { N = 20000 };
    static uint32_t a[N], b[N], c[N];
    double sum2 = 0.0;
    int k, differ = 0;
    noisy_counts(7u, 2.0, a, N);
    noisy_counts(7u, 2.0, b, N);
    noisy_counts(8u, 2.0, c, N);
    for (k = 0; k < N; ++k) {
        double v = a[k] > 2048u ? (double)a[k] - 4096.0 : (double)a[k]; /* gamma = 0 */
        ck_assert_uint_eq(a[k], b[k]);
        differ += a[k] != c[k];
        sum2 += v * v;
    }
    ck_assert_int_gt(differ, N / 2);
    /* rounded N(0, 2^2): variance 4 + 1/12 */
    ck_assert_double_eq_tol(sqrt(sum2 / N), sqrt(4.0 + 1.0 / 12.0), 0.05);
    /* no noise: exact */
    noisy_counts(7u, 0.0, a, 10);
    for (k = 0; k < 10; ++k) {
        ck_assert_uint_eq(a[k], 0u);
    }
}
END_TEST

static Suite *suite(void)
{
    Suite *s = suite_create("sim_sensors");
    TCase *tc = tcase_create("sensors");
    tcase_add_test(tc, test_defaults);
    tcase_add_test(tc, test_tick_function);
    tcase_add_test(tc, test_ticks_delta_wraps);
    tcase_add_test(tc, test_ticks_straight_drive);
    tcase_add_test(tc, test_ticks_spin_in_place);
    tcase_add_test(tc, test_ticks_counter_wraps);
    tcase_add_test(tc, test_hitch_count_mapping);
    tcase_add_test(tc, test_sample_hitch_counts_and_ideal);
    tcase_add_test(tc, test_sample_hitch_sign);
    tcase_add_test(tc, test_rng_reference);
    tcase_add_test(tc, test_rng_normal_moments);
    tcase_add_test(tc, test_hitch_noise_seeded);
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
    return failed == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}
