/* Simulated wheel and hitch encoders; see marv_sim/sensors.h. */
#include "marv_sim/sensors.h"

#include <math.h>
#include <string.h>

#define TWO_PI (2.0 * MARV_SIM_PI)

void marv_sim_sensor_params_default(marv_sim_sensor_params *p)
{
    int i;
    if (p == NULL) {
        return;
    }
    memset(p, 0, sizeof(*p));
    for (i = 0; i < MARV_SIM_MAX_ELEMENTS; ++i) {
        p->hitch_sign[i] = 1;
    }
    p->mode = MARV_SIM_SENSORS_IDEAL;
    p->wheel_ticks_per_rev = MARV_SIM_P3DX_TICKS_PER_REV;
    p->hitch_counts_per_rev = MARV_SIM_HITCH_COUNTS_12BIT;
    p->hitch_noise_std = 0.0;
    p->seed = 1u;
}

int marv_sim_sensor_params_validate(const marv_sim_sensor_params *p)
{
    int i;
    if (p == NULL) {
        return MARV_SIM_E_NULL;
    }
    if (p->mode != MARV_SIM_SENSORS_IDEAL && p->mode != MARV_SIM_SENSORS_ENCODERS) {
        return MARV_SIM_E_SENSOR_MODE;
    }
    if (p->wheel_ticks_per_rev < 1u) {
        return MARV_SIM_E_WHEEL_TICKS;
    }
    if (p->hitch_counts_per_rev < 2u) {
        return MARV_SIM_E_HITCH_RES;
    }
    for (i = 0; i < MARV_SIM_MAX_ELEMENTS; ++i) {
        if (!isfinite(p->hitch_offset[i])) {
            return MARV_SIM_E_HITCH_OFFSET;
        }
    }
    for (i = 1; i < MARV_SIM_MAX_ELEMENTS; ++i) {
        if (p->hitch_sign[i] != 1 && p->hitch_sign[i] != -1) {
            return MARV_SIM_E_HITCH_SIGN;
        }
    }
    if (!isfinite(p->hitch_noise_std) || !(p->hitch_noise_std >= 0.0)) {
        return MARV_SIM_E_HITCH_NOISE;
    }
    return MARV_SIM_OK;
}

int marv_sim_sensors_init(marv_sim_sensors *s, const marv_sim_sensor_params *p)
{
    int rc;
    if (s == NULL || p == NULL) {
        return MARV_SIM_E_NULL;
    }
    memset(s, 0, sizeof(*s));
    rc = marv_sim_sensor_params_validate(p);
    if (rc != MARV_SIM_OK) {
        return rc;
    }
    s->p = *p;
    marv_sim_rng_seed(&s->rng, p->seed);
    s->initialised = 1;
    return MARV_SIM_OK;
}

uint32_t marv_sim_wheel_ticks(double travel_m, double wheel_radius_m, uint32_t ticks_per_rev,
                              uint32_t initial_ticks)
{
    double revs, ticks_d;
    int64_t ticks;
    uint64_t u;
    if (!isfinite(travel_m) || !(wheel_radius_m > 0.0)) {
        return initial_ticks;
    }
    revs = travel_m / (TWO_PI * wheel_radius_m);
    ticks_d = floor(revs * (double)ticks_per_rev);
    /* Keep the conversion defined; far beyond any realistic travel anyway. */
    ticks_d = fmod(ticks_d, 4294967296.0);
    ticks = (int64_t)ticks_d;
    u = (uint64_t)ticks + (uint64_t)initial_ticks; /* modulo 2^64, then cut to 32 bits */
    return (uint32_t)(u & UINT64_C(0xFFFFFFFF));
}

int32_t marv_sim_ticks_delta(uint32_t now, uint32_t prev)
{
    uint32_t d = now - prev;
    if (d <= (uint32_t)INT32_MAX) {
        return (int32_t)d;
    }
    return -(int32_t)(UINT32_MAX - d) - 1;
}

double marv_sim_ticks_to_metres(int32_t ticks, double wheel_radius_m, uint32_t ticks_per_rev)
{
    return (double)ticks / (double)ticks_per_rev * TWO_PI * wheel_radius_m;
}

uint32_t marv_sim_hitch_count(double gamma, double offset, uint32_t counts_per_rev,
                              double noise_counts)
{
    double res = (double)counts_per_rev;
    double v, m;
    if (counts_per_rev == 0u || !isfinite(gamma) || !isfinite(offset) ||
        !isfinite(noise_counts)) {
        return 0u;
    }
    v = floor((gamma + offset) * res / TWO_PI + noise_counts + 0.5);
    m = fmod(v, res);
    if (m < 0.0) {
        m += res;
    }
    if (m >= res) { /* -0.0 + res rounding guard */
        m = 0.0;
    }
    return (uint32_t)m;
}

double marv_sim_hitch_decode(uint32_t count, double offset, uint32_t counts_per_rev)
{
    double a;
    if (counts_per_rev == 0u) {
        return 0.0;
    }
    a = (double)(count % counts_per_rev) * TWO_PI / (double)counts_per_rev - offset;
    a = fmod(a, TWO_PI);
    if (a > MARV_SIM_PI) {
        a -= TWO_PI;
    } else if (a <= -MARV_SIM_PI) {
        a += TWO_PI;
    }
    return a;
}

int marv_sim_sensors_sample(marv_sim_sensors *s, const marv_sim_plant *pl,
                            marv_sim_measurement *m)
{
    int i, n;
    if (s == NULL || pl == NULL || m == NULL) {
        return MARV_SIM_E_NULL;
    }
    if (!s->initialised || !pl->initialised) {
        return MARV_SIM_E_NOT_INIT;
    }
    n = pl->p.n_trailers;
    if (n < 1 || n > MARV_SIM_MAX_TRAILERS) {
        return MARV_SIM_E_SENSOR_N;
    }
    memset(m, 0, sizeof(*m));
    m->mode = s->p.mode;
    m->t = pl->t;
    m->n_trailers = n;
    for (i = 0; i < 2; ++i) {
        m->wheel_ticks[i] = marv_sim_wheel_ticks(pl->s.wheel_travel[i], pl->p.wheel_radius,
                                                 s->p.wheel_ticks_per_rev,
                                                 s->p.initial_ticks[i]);
    }
    for (i = 1; i <= n; ++i) {
        double noise = 0.0;
        if (s->p.hitch_noise_std > 0.0) {
            noise = s->p.hitch_noise_std * marv_sim_rng_normal(&s->rng);
        }
        m->hitch_count[i] = marv_sim_hitch_count((double)s->p.hitch_sign[i] * pl->s.gamma[i],
                                                 s->p.hitch_offset[i],
                                                 s->p.hitch_counts_per_rev, noise);
    }
    if (s->p.mode == MARV_SIM_SENSORS_IDEAL) {
        m->ideal_valid = 1;
        marv_sim_plant_get_output(pl, &m->ideal);
    }
    return MARV_SIM_OK;
}
