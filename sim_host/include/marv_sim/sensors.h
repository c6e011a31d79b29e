/**
 * @file sensors.h
 * @brief Simulated sensors: IDEAL (the exact plant state, as in the paper) or ENCODERS
 *        (cumulative wrapping wheel encoder ticks + absolute hitch encoders, optional seeded
 *        Gaussian noise on the hitch counts). Deterministic for a given seed.
 *
 * Wheel ticks: ticks = floor(travel / (2 pi r) * ticks_per_rev) + initial_ticks, taken modulo
 * 2^32 (uint32 counter that wraps both ways; forward travel counts up on both wheels). Use
 * marv_sim_ticks_delta() for wrap-safe differences.
 * Hitch counts: count = round((sign * gamma + offset) * counts_per_rev / (2 pi) + noise) mod
 * counts_per_rev, noise ~ N(0, hitch_noise_std^2) counts, round = floor(x + 0.5); sign = -1
 * for an encoder that counts the other way (marv_sim_hitch_count() takes sign * gamma).
 */
#ifndef MARV_SIM_SENSORS_H
#define MARV_SIM_SENSORS_H

#include <stdint.h>

#include "marv_sim/plant.h"
#include "marv_sim/rng.h"

#ifdef __cplusplus
extern "C" {
#endif

#define MARV_SIM_E_SENSOR_MODE (-1050)   /**< mode not IDEAL/ENCODERS */
#define MARV_SIM_E_WHEEL_TICKS (-1051)   /**< wheel_ticks_per_rev == 0 */
#define MARV_SIM_E_HITCH_RES (-1052)     /**< hitch_counts_per_rev < 2 */
#define MARV_SIM_E_HITCH_OFFSET (-1053)  /**< a hitch offset is non-finite */
#define MARV_SIM_E_HITCH_NOISE (-1054)   /**< hitch noise std non-finite or < 0 */
#define MARV_SIM_E_SENSOR_N (-1055)      /**< plant n_trailers outside 1..MAX */
#define MARV_SIM_E_HITCH_SIGN (-1056)    /**< a hitch sign (1..N) neither +1 nor -1 */

/** Real P3-DX: 500-line encoder x 4 (quadrature) x 38.3 gearbox = 76600 ticks per wheel rev. */
#define MARV_SIM_P3DX_TICKS_PER_REV 76600u
/** 12-bit absolute hitch encoder. */
#define MARV_SIM_HITCH_COUNTS_12BIT 4096u

typedef enum {
    MARV_SIM_SENSORS_IDEAL = 0,
    MARV_SIM_SENSORS_ENCODERS = 1
} marv_sim_sensor_mode;

typedef struct {
    marv_sim_sensor_mode mode;
    uint32_t wheel_ticks_per_rev;                  /**< >= 1; default 76600 */
    uint32_t initial_ticks[2];                     /**< counter value at zero travel (L, R) */
    uint32_t hitch_counts_per_rev;                 /**< >= 2; default 4096 */
    double hitch_offset[MARV_SIM_MAX_ELEMENTS];    /**< rad, per hitch 1..N (index 0 unused) */
    int hitch_sign[MARV_SIM_MAX_ELEMENTS];         /**< +1 / -1 counting direction, 1..N */
    double hitch_noise_std;                        /**< counts, >= 0; 0 = no noise */
    uint64_t seed;                                 /**< PRNG seed for the noise */
} marv_sim_sensor_params;

typedef struct {
    marv_sim_sensor_params p;
    marv_sim_rng rng;
    int initialised;
} marv_sim_sensors;

typedef struct {
    marv_sim_sensor_mode mode;
    double t;                                      /**< plant time of the sample, s */
    int n_trailers;
    int ideal_valid;                               /**< 1 in IDEAL mode, else 0 */
    marv_sim_plant_output ideal;                   /**< exact state; zeroed unless ideal_valid */
    uint32_t wheel_ticks[2];                       /**< cumulative, wrapping (0 left, 1 right) */
    uint32_t hitch_count[MARV_SIM_MAX_ELEMENTS];   /**< hitch 1..N (index 0 unused) */
} marv_sim_measurement;

/** Defaults: IDEAL, 76600 ticks/rev, initial ticks 0, 4096 counts/rev, no offsets, signs +1,
 *  no noise, seed 1. */
void marv_sim_sensor_params_default(marv_sim_sensor_params *p);
/** 0 or the first failing MARV_SIM_E_* code. */
int marv_sim_sensor_params_validate(const marv_sim_sensor_params *p);
/** Validate, copy, seed the PRNG. */
int marv_sim_sensors_init(marv_sim_sensors *s, const marv_sim_sensor_params *p);
/**
 * Sample the plant. Raw encoder values are filled in both modes (hitch noise is drawn in
 * both, hitch 1..N in order, so the PRNG sequence does not depend on the mode); the exact
 * state only in IDEAL mode.
 */
int marv_sim_sensors_sample(marv_sim_sensors *s, const marv_sim_plant *pl,
                            marv_sim_measurement *m);

/** Cumulative wrapping tick counter for a wheel travel (see file comment). */
uint32_t marv_sim_wheel_ticks(double travel_m, double wheel_radius_m, uint32_t ticks_per_rev,
                              uint32_t initial_ticks);
/** Wrap-safe signed difference now - prev of two uint32 tick counters. */
int32_t marv_sim_ticks_delta(uint32_t now, uint32_t prev);
/** Distance for a tick difference. */
double marv_sim_ticks_to_metres(int32_t ticks, double wheel_radius_m, uint32_t ticks_per_rev);
/** Absolute hitch encoder count (see file comment); noise_counts is added before rounding. */
uint32_t marv_sim_hitch_count(double gamma, double offset, uint32_t counts_per_rev,
                              double noise_counts);
/** Inverse of marv_sim_hitch_count() without noise: angle in (-pi, pi]. */
double marv_sim_hitch_decode(uint32_t count, double offset, uint32_t counts_per_rev);

#ifdef __cplusplus
}
#endif

#endif /* MARV_SIM_SENSORS_H */
