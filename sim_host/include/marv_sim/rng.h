/**
 * @file rng.h
 * @brief Small deterministic PRNG (splitmix64) for the simulator: no global state, no rand().
 */
#ifndef MARV_SIM_RNG_H
#define MARV_SIM_RNG_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    uint64_t state;
    int have_spare;   /**< Box-Muller produces pairs; the second is kept here */
    double spare;
} marv_sim_rng;

/** Seed the generator (any 64-bit value, 0 included). */
void marv_sim_rng_seed(marv_sim_rng *r, uint64_t seed);
/** Next 64 raw bits (splitmix64, Steele/Lea/Flood 2014). */
uint64_t marv_sim_rng_next(marv_sim_rng *r);
/** Uniform in [0, 1) with 53 random bits. */
double marv_sim_rng_uniform(marv_sim_rng *r);
/** Standard normal (Box-Muller). */
double marv_sim_rng_normal(marv_sim_rng *r);

#ifdef __cplusplus
}
#endif

#endif /* MARV_SIM_RNG_H */
