/* splitmix64 and Box-Muller; own implementation, deterministic for a given seed. */
#include "marv_sim/rng.h"

#include <math.h>
#include <stddef.h>

void marv_sim_rng_seed(marv_sim_rng *r, uint64_t seed)
{
    if (r == NULL) {
        return;
    }
    r->state = seed;
    r->have_spare = 0;
    r->spare = 0.0;
}

uint64_t marv_sim_rng_next(marv_sim_rng *r)
{
    uint64_t z;
    r->state += UINT64_C(0x9E3779B97F4A7C15);
    z = r->state;
    z = (z ^ (z >> 30)) * UINT64_C(0xBF58476D1CE4E5B9);
    z = (z ^ (z >> 27)) * UINT64_C(0x94D049BB133111EB);
    return z ^ (z >> 31);
}

double marv_sim_rng_uniform(marv_sim_rng *r)
{
    return (double)(marv_sim_rng_next(r) >> 11) * (1.0 / 9007199254740992.0);
}

double marv_sim_rng_normal(marv_sim_rng *r)
{
    double u1, u2, rad;
    if (r->have_spare) {
        r->have_spare = 0;
        return r->spare;
    }
    u1 = 1.0 - marv_sim_rng_uniform(r); /* (0, 1]: log is finite */
    u2 = marv_sim_rng_uniform(r);
    rad = sqrt(-2.0 * log(u1));
    r->spare = rad * sin(2.0 * 3.14159265358979323846 * u2);
    r->have_spare = 1;
    return rad * cos(2.0 * 3.14159265358979323846 * u2);
}
