/* Helpers shared by the unit tests (not part of the firmware). */
#ifndef MARV_TEST_UTIL_H
#define MARV_TEST_UTIL_H

#include <stdint.h>

/* Tiny seeded LCG (Numerical Recipes constants): uniform in [0, 1). One state per test file. */
static uint32_t lcg_state;
static void lcg_seed(uint32_t s) { lcg_state = s; }
static double lcg_uniform(void)
{
    lcg_state = lcg_state * 1664525u + 1013904223u;
    return (double)(lcg_state >> 8) / 16777216.0;
}
static double lcg_range(double lo, double hi) { return lo + (hi - lo) * lcg_uniform(); }

#endif /* MARV_TEST_UTIL_H */
