/* A mission -> the controller's configuration and start pose. See marv_mission.h. */
#include "marv/marv_mission.h"

#include <stddef.h>

#include "marv/marv_math.h"

/* The fastest wheel the tick plausibility limit allows for (the controller's speed limit). */
#define WHEEL_SPEED_MAX_MPS MARV_R(2.0)
#if MARV_FIXED
#define TICK_STEP_MIN 1000u
#define TICK_STEP_MAX 1000000000u
#else
#define TICK_STEP_MIN MARV_R(1000.0)
#define TICK_STEP_MAX MARV_R(1.0e9)
#endif

static int n_of(const marv_mission_params *m)
{
    return m->chain.n_trailers;
}

/* The start point is finite and within the extent a path may have (MARV_PATH_MAX_EXTENT):
 * far beyond it the float32 positions of the estimator and the tracker overflow. */
static int start_xy_ok(const marv_mission_params *m)
{
    return marv_isfinite(m->start.x_m) && marv_isfinite(m->start.y_m) &&
           !marv_gt(marv_fabs(m->start.x_m), MARV_PATH_MAX_EXTENT) &&
           !marv_gt(marv_fabs(m->start.y_m), MARV_PATH_MAX_EXTENT);
}

int marv_mission_validate(const marv_mission_params *m)
{
    int i;
    int n;
    if (m == NULL) {
        return MARV_E_NULL;
    }
    switch (m->path.type) {
    case MARV_PATH_LEMNISCATE:
    case MARV_PATH_CIRCLE:
    case MARV_PATH_LINE:
        break;
    case MARV_PATH_POLYLINE:
        if (m->path.n_points < 2u || m->path.n_points > (uint32_t)MARV_MISSION_MAX_POINTS) {
            return MARV_MISSION_E_POINTS;
        }
        break;
    case MARV_PATH_NONE:
    default:
        return MARV_MISSION_E_PATH_TYPE;
    }
    if (!marv_isfinite(m->speed_mps) || marv_eq(m->speed_mps, MARV_R(0.0)) ||
        marv_gt(marv_fabs(m->speed_mps), MARV_MISSION_SPEED_MAX)) {
        return MARV_MISSION_E_SPEED;
    }
    if (m->drive != MARV_DRIVE_AUTO && m->drive != MARV_DRIVE_REVERSE &&
        m->drive != MARV_DRIVE_FORWARD) {
        return MARV_MISSION_E_DRIVE;
    }
    if (!marv_isfinite(m->duration_s) || !marv_gt(m->duration_s, MARV_R(0.0))) {
        return MARV_MISSION_E_DURATION;
    }
    if (m->period_ms == 0u || m->period_ms > MARV_MISSION_PERIOD_MAX_MS) {
        return MARV_MISSION_E_PERIOD;
    }
    if (m->calib.wheel_ticks_per_rev == 0u) {
        return MARV_MISSION_E_TICKS;
    }
    if (m->calib.hitch_counts_per_rev < 2u ||
        m->calib.hitch_counts_per_rev > MARV_MISSION_HITCH_RES_MAX) {
        return MARV_MISSION_E_HITCH_RES;
    }
    /* the trailer count itself is the chain's to check; only index what exists */
    n = n_of(m);
    if (n < 1 || n > MARV_MAX_TRAILERS) {
        return MARV_CHAIN_E_N;
    }
    for (i = 1; i <= n; ++i) {
        if (!marv_isfinite(m->calib.hitch_offset_rad[i])) {
            return MARV_MISSION_E_HITCH_OFFSET;
        }
    }
    for (i = 1; i <= n; ++i) {
        if (m->calib.hitch_sign[i] != 1 && m->calib.hitch_sign[i] != -1) {
            return MARV_MISSION_E_HITCH_SIGN;
        }
    }
    if ((m->limits.u_enabled != 0 && m->limits.u_enabled != 1) ||
        (m->limits.w_enabled != 0 && m->limits.w_enabled != 1)) {
        return MARV_MISSION_E_LIMIT_FLAG;
    }
    if (!start_xy_ok(m) || !marv_isfinite(m->start.psi_N_rad)) {
        return MARV_MISSION_E_START;
    }
    for (i = 1; i <= n; ++i) {
        if (!marv_isfinite(m->start.gamma_rad[i])) {
            return MARV_MISSION_E_START;
        }
    }
    return MARV_OK;
}

static int path_from_mission(const marv_mission_path *p, marv_path *path)
{
    switch (p->type) {
    case MARV_PATH_LEMNISCATE:
        return marv_path_init_lemniscate(path, p->a_m);
    case MARV_PATH_CIRCLE:
        return marv_path_init_circle(path, p->r_m);
    case MARV_PATH_LINE:
        return marv_path_init_line_heading(path, p->x0_m, p->y0_m, p->heading_rad);
    case MARV_PATH_POLYLINE:
        return marv_path_init_polyline(path, p->x_m, p->y_m, (size_t)p->n_points);
    case MARV_PATH_NONE:
    default:
        return MARV_MISSION_E_PATH_TYPE;
    }
}

/* The period in seconds (period_ms <= MARV_MISSION_PERIOD_MAX_MS, validated). */
static marv_real period_s(uint32_t period_ms)
{
#if MARV_FIXED
    /* MARV_R(0.001) is 66 LSB (0.7 % off): the ratio ms / 1000, rounded once (0.5 LSB), as the
     * controller's check of dyn.dt computes it */
    return marv_div(marv_from_int((int32_t)period_ms), MARV_R(1000.0), MARV_R(0.0));
#else
    return marv_mul(marv_from_int((int32_t)period_ms), MARV_R(0.001));
#endif
}

#if MARV_FIXED
/* The count a hitch encoder with this mounting offset reads at gamma = 0:
 * floor(offset / (2 pi) * counts + 0.5) modulo counts (counts in 2..2^24, offset finite).
 * Q16.16 holds neither counts nor offset * counts: the offset wrapped to [0, 2 pi) times
 * counts = hi * 4096 + lo (hi <= 4096, lo < 4096) in two parts below 4096 counts each, the
 * integer part of the first added as an integer (error below 0.1 count, plus 2 pi's rounding
 * in Q16.16: 4.6e-7 relative, 8 counts at 2^24; an offset beyond +-pi is reduced with that
 * 2 pi, 0.19 LSB short per turn). */
#define ZERO_SPLIT 4096u
static uint32_t hitch_zero_count(marv_real offset_rad, uint32_t counts)
{
    const uint32_t hi = counts / ZERO_SPLIT;
    const uint32_t lo = counts % ZERO_SPLIT;
    marv_real w = marv_wrap_angle(offset_rad); /* (-pi, pi] */
    marv_real a;
    marv_real a_int;
    marv_real rest;
    uint32_t z;
    if (marv_lt(w, MARV_R(0.0))) {
        w = marv_add(w, MARV_TWO_PI); /* [0, 2 pi) */
    }
    /* w * hi < 25736 and w * lo < 25736: in range */
    a = marv_div(marv_mul(w, marv_from_int((int32_t)hi)), MARV_TWO_PI, MARV_R(0.0)); /* < 4096 */
    a_int = marv_floor(a);
    rest = marv_add(marv_mul(marv_sub(a, a_int), marv_from_int((int32_t)ZERO_SPLIT)),
                    marv_div(marv_mul(w, marv_from_int((int32_t)lo)), MARV_TWO_PI, MARV_R(0.0)));
    z = ((uint32_t)marv_trunc_i32(a_int) * ZERO_SPLIT) +
        (uint32_t)marv_trunc_i32(marv_floor(marv_add(rest, MARV_R(0.5)))); /* <= counts */
    return z % counts;
}

/* Twice the ticks of the fastest wheel over one period, within [1000, 1e9]. Q16.16 holds
 * neither ticks_per_rev (default 76600) nor the result, and 1 ms is 66 LSB: the wheel's
 * revolutions per second at twice the fastest speed, k = 2 * 2 m/s / (2 pi r) in [0.0064, 637]
 * (r in 1 mm..100 m), as floor(k) + round(frac(k) * 2^14) / 2^14, times ticks * period_ms / 1000
 * (period_ms <= 10000, validated) in 64-bit integers (marv_u64_div: no C library 64-bit
 * division on the microcontroller). Relative error: 1.2e-5 for r in
 * 0.1..1 m, 3e-3 at r = 100 m (k near 420 LSB), 8e-4 at 1 mm (2 pi r near 410 LSB); the limit
 * has a margin of 2. */
static uint32_t max_tick_step(uint32_t period_ms, marv_real wheel_radius_m, uint32_t ticks_per_rev)
{
    const marv_real wheel_rev_m = marv_mul(MARV_TWO_PI, wheel_radius_m);
    const marv_real k = marv_div(marv_mul(MARV_R(2.0), WHEEL_SPEED_MAX_MPS), wheel_rev_m,
                                 MARV_R(32767.0));
    const marv_real whole = marv_floor(k);
    const uint64_t frac14 = (uint64_t)marv_round_sat_i32(
        marv_mul(marv_sub(k, whole), MARV_R(16384.0)), 0, 16384);
    const uint64_t tm = (uint64_t)ticks_per_rev * (uint64_t)period_ms; /* < 4.3e13 */
    uint64_t per_period =
        marv_u64_div(((uint64_t)marv_trunc_i32(whole) * tm) + ((frac14 * tm) >> 14), 1000u);
    if (per_period < (uint64_t)TICK_STEP_MIN) {
        per_period = (uint64_t)TICK_STEP_MIN;
    }
    if (per_period > (uint64_t)TICK_STEP_MAX) {
        per_period = (uint64_t)TICK_STEP_MAX;
    }
    return (uint32_t)per_period;
}
#else
/* Float only, so that this mapping's code stays that of C's operators (the M4F image is 44 B
 * within its flash budget): a / b unguarded (the divisors here are 2 pi and counts >= 2), and
 * C's conversion of a uint32_t (ticks_per_rev may exceed INT32_MAX; marv_from_int takes an
 * int32_t). */
static marv_real from_u32(uint32_t n) { return (marv_real)n; }

/* The count a hitch encoder with this mounting offset reads at gamma = 0:
 * floor(offset / (2 pi) * counts + 0.5) modulo counts (counts in 2..2^24, offset finite). */
static uint32_t hitch_zero_count(marv_real offset_rad, uint32_t counts)
{
    const marv_real res = marv_from_int((int32_t)counts);
    marv_real z = marv_mul(marv_quot(offset_rad, MARV_TWO_PI), res);
    marv_real r;
    z = marv_sub(z, marv_mul(res, marv_floor(marv_quot(z, res)))); /* [0, counts], whatever the offset */
    r = marv_floor(marv_add(z, MARV_R(0.5)));
    if (marv_lt(r, MARV_R(0.0))) {
        r = MARV_R(0.0);
    }
    if (marv_ge(r, res)) {
        r = marv_sub(r, res);
    }
    if (marv_ge(r, res)) {
        r = MARV_R(0.0); /* float rounding at the top of the range */
    }
    return (uint32_t)marv_trunc_i32(r);
}

/* Twice the ticks of the fastest wheel over one period, within [1000, 1e9]. */
static uint32_t max_tick_step(uint32_t period_ms, marv_real wheel_radius_m, uint32_t ticks_per_rev)
{
    const marv_real wheel_rev_m = marv_mul(MARV_TWO_PI, wheel_radius_m);
    marv_real per_period = marv_mul(marv_div(marv_mul(marv_mul(MARV_R(2.0), WHEEL_SPEED_MAX_MPS),
                                                      period_s(period_ms)),
                                             wheel_rev_m, TICK_STEP_MAX),
                                    from_u32(ticks_per_rev));
    if (!marv_isfinite(per_period)) {
        per_period = TICK_STEP_MAX;
    }
    per_period = marv_clamp(per_period, TICK_STEP_MIN, TICK_STEP_MAX);
    return (uint32_t)marv_trunc_i32(per_period);
}
#endif

int marv_mission_controller_config(const marv_mission_params *m, marv_controller_config *cfg)
{
    marv_supervisor sup;
    int rc;
    int i;
    int n;
    if (m == NULL || cfg == NULL) {
        return MARV_E_NULL;
    }
    rc = marv_controller_default_config(cfg);
    if (rc != MARV_OK) {
        return rc;
    }
    rc = marv_mission_validate(m);
    if (rc != MARV_OK) {
        return rc;
    }
    n = n_of(m);

    /* vehicle geometry */
    cfg->chain = m->chain;
    rc = marv_chain_validate(&cfg->chain);
    if (rc != MARV_OK) {
        return rc;
    }

    /* path, speed, drive, period */
    rc = path_from_mission(&m->path, &cfg->path);
    if (rc != MARV_OK) {
        return rc;
    }
    cfg->speed_mps = m->speed_mps;
    cfg->drive = m->drive;
    cfg->period_ms = m->period_ms;
    cfg->sup.period_ms = m->period_ms;

    /* the compensator: its model and the nominal gains */
    cfg->dyn.theta1 = m->theta[0];
    cfg->dyn.theta2 = m->theta[1];
    cfg->dyn.theta3 = m->theta[2];
    cfg->dyn.theta4 = m->theta[3];
    cfg->dyn.theta5 = m->theta[4];
    cfg->dyn.theta6 = m->theta[5];
    cfg->dyn.ku = m->gains.ku;
    cfg->dyn.kw = m->gains.kw;
    cfg->dyn.dt = period_s(m->period_ms);
    rc = marv_dyn_validate(&cfg->dyn);
    if (rc != MARV_OK) {
        return rc;
    }

    /* gains and the adjustment method */
    rc = marv_gains_default_params(&cfg->gains, n);
    if (rc != MARV_OK) {
        return rc;
    }
    cfg->gains.method = m->gains.method;
    cfg->gains.unit = m->gains.unit;
    cfg->gains.sign = m->gains.sign;
    cfg->gains.update = m->gains.update;
    cfg->gains.K1 = m->gains.K1;
    cfg->gains.K2 = m->gains.K2;
    cfg->gains.ku = m->gains.ku;
    cfg->gains.kw = m->gains.kw;
    cfg->gains.lambda_K1 = m->gains.lambda_K1;
    cfg->gains.lambda_ku = m->gains.lambda_ku;
    cfg->gains.lambda_kw = m->gains.lambda_kw;
    rc = marv_gains_validate(&cfg->gains);
    if (rc != MARV_OK) {
        return rc;
    }
    if (m->gains.input != MARV_GAIN_INPUT_KINEMATIC && m->gains.input != MARV_GAIN_INPUT_COMMAND) {
        return MARV_CTRL_E_GAIN_INPUT;
    }
    cfg->gain_input = m->gains.input;
    if (m->gains.law != MARV_LAW_PAPER && m->gains.law != MARV_LAW_BEST) {
        return MARV_CTRL_E_LAW;
    }
    cfg->law = m->gains.law;
    cfg->best.disabled = m->gains.best_disabled;
    rc = marv_best_validate(&cfg->best);
    if (rc != MARV_OK) {
        return rc;
    }

    /* supervisor: the jackknife guard, saturation and command limits */
    cfg->sup.jackknife_limit_rad = m->limits.jackknife_rad;
    cfg->sup.saturation = m->limits.saturation;
    cfg->sup.u_max_mps = m->limits.u_enabled ? m->limits.u_max_mps : MARV_MISSION_NO_LIMIT;
    cfg->sup.w_max_rps = m->limits.w_enabled ? m->limits.w_max_rps : MARV_MISSION_NO_LIMIT;
    rc = marv_supervisor_init(&sup, &cfg->sup);
    if (rc != MARV_OK) {
        return rc;
    }

    /* estimator: the sensors' resolution and calibration */
    marv_estimator_default_params(&cfg->est);
    cfg->est.n_hitches = (uint32_t)n;
    cfg->est.wheel_radius_m = cfg->chain.wheel_radius_m;
    cfg->est.track_width_m = cfg->chain.track_m;
    cfg->est.ticks_per_rev = m->calib.wheel_ticks_per_rev;
    cfg->est.hitch_resolution = m->calib.hitch_counts_per_rev;
    for (i = 0; i < MARV_MAX_TRAILERS; ++i) {
        cfg->est.hitch_zero[i] = 0u;
        cfg->est.hitch_sign[i] = 1;
    }
    for (i = 1; i <= n; ++i) {
        cfg->est.hitch_zero[i - 1] =
            hitch_zero_count(m->calib.hitch_offset_rad[i], m->calib.hitch_counts_per_rev);
        cfg->est.hitch_sign[i - 1] = m->calib.hitch_sign[i];
    }
    cfg->est.max_tick_step = max_tick_step(m->period_ms, cfg->chain.wheel_radius_m,
                                           m->calib.wheel_ticks_per_rev);
    return marv_estimator_check_params(&cfg->est);
}

int marv_mission_start_pose(const marv_mission_params *m, const marv_controller_config *cfg,
                            marv_pose *tractor, marv_real gamma[])
{
    int i;
    int rc;
    if (tractor != NULL) {
        tractor->x = MARV_R(0.0);
        tractor->y = MARV_R(0.0);
        tractor->psi = MARV_R(0.0);
    }
    if (gamma != NULL) {
        for (i = 0; i <= MARV_MAX_TRAILERS; ++i) {
            gamma[i] = MARV_R(0.0);
        }
    }
    if (m == NULL || cfg == NULL || tractor == NULL || gamma == NULL) {
        return MARV_E_NULL;
    }
    if (cfg->chain.n_trailers != m->chain.n_trailers) {
        return MARV_MISSION_E_CONFIG;
    }
    rc = marv_chain_validate(&cfg->chain);
    if (rc != MARV_OK) {
        return rc;
    }
    if (!start_xy_ok(m) || !marv_isfinite(m->start.psi_N_rad)) {
        return MARV_MISSION_E_START;
    }
    for (i = 1; i <= cfg->chain.n_trailers; ++i) {
        if (!marv_isfinite(m->start.gamma_rad[i])) {
            return MARV_MISSION_E_START;
        }
        gamma[i] = m->start.gamma_rad[i];
    }
    /* the point b BEHIND the last axle, whatever the drive: alpha = pi */
    rc = marv_chain_tractor_from_control(&cfg->chain, m->start.x_m, m->start.y_m,
                                         m->start.psi_N_rad, gamma, MARV_PI, tractor);
    if (rc != MARV_OK) {
        for (i = 0; i <= MARV_MAX_TRAILERS; ++i) {
            gamma[i] = MARV_R(0.0);
        }
    }
    return rc;
}
