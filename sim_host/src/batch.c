/* Batch mode: plant + controller core in lockstep. See marv_sim/batch.h. */
#include "marv_sim/batch.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "marv/marv_math.h"

static int fail(char *err, size_t errlen, int code, const char *msg)
{
    if (err != NULL && errlen > 0) {
        snprintf(err, errlen, "%s", msg);
    }
    return code;
}

/* The controller core this program was built with (every result says it). */
#if MARV_FIXED
#define MARV_SIM_CORE_NAME "fixed"
#else
#define MARV_SIM_CORE_NAME "float"
#endif

static marv_real f(double x) { return marv_from_double(x); }

int marv_sim_mission_config(const marv_sim_scenario *sc, marv_mission_params *mp,
                            marv_controller_config *cfg, char *err, size_t errlen)
{
    char msg[160];
    int rc;
    if (sc == NULL || mp == NULL || cfg == NULL) {
        return fail(err, errlen, MARV_E_NULL, "internal: NULL argument");
    }
    if (marv_mission_to_params(&sc->mission, mp) != 0) {
        return fail(err, errlen, MARV_SIM_BATCH_E_CONFIG, "internal: mission conversion failed");
    }
    rc = marv_mission_controller_config(mp, cfg);
    if (rc != MARV_OK) {
        snprintf(msg, sizeof(msg), "%s: rejected by the controller (code %d)",
                 marv_mission_section_of_code(rc), rc);
        return fail(err, errlen, MARV_SIM_BATCH_E_CONFIG, msg);
    }
    return MARV_OK;
}

/* The plant-side faults of the scenario (docs/faults.md) on one sample: the hitch readings
 * of the encoders (an invalid reading is no reading, as the node treats it on the bus), or
 * the hitch-offset faults on an ideal sensor's angles. */
static void fault_sample(const marv_sim_scenario *sc, marv_sim_hitch_faults *hf,
                         const marv_sim_plant *pl, marv_sim_measurement *m, int *hitch_valid)
{
    unsigned valid = 0xFu;
    *hitch_valid = 1;
    if (sc->faults.n == 0 || m->mode == MARV_SIM_SENSORS_IDEAL) {
        return;
    }
    marv_sim_hitch_faults_apply(hf, pl->t, pl->p.n_trailers, sc->mission.encoders.hitch_counts_per_rev,
                                m->hitch_count, &valid);
    *hitch_valid = (valid & ((1u << pl->p.n_trailers) - 1u)) == ((1u << pl->p.n_trailers) - 1u);
}

static void fill_inputs(const marv_sim_scenario *sc, const marv_sim_measurement *m,
                        const marv_sim_plant *pl, uint32_t now_ms, int hitch_valid,
                        marv_controller_inputs *in)
{
    int i;
    memset(in, 0, sizeof(*in));
    if (m->mode == MARV_SIM_SENSORS_IDEAL) {
        in->ideal = 1;
        in->x0 = f(pl->s.x0);
        in->y0 = f(pl->s.y0);
        in->psi0 = f(pl->s.psi0);
        in->u0 = f(pl->s.u0);
        in->w0 = f(pl->s.w0);
        for (i = 1; i <= pl->p.n_trailers; ++i) {
            /* an encoder whose zero is off reads the angle that far off (counting direction
             * as mounted) */
            in->gamma[i] = f(pl->s.gamma[i] + (double)sc->mission.encoders.hitch_sign[i] *
                                                  marv_sim_faults_hitch_offset(&sc->faults, i));
        }
        return;
    }
    in->have_wheel = 1;
    in->wheel_time_ms = now_ms;
    in->left_ticks = m->wheel_ticks[0];
    in->right_ticks = m->wheel_ticks[1];
    in->have_hitch = hitch_valid;
    in->hitch_time_ms = now_ms;
    for (i = 1; i <= pl->p.n_trailers; ++i) {
        in->hitch_counts[i] = m->hitch_count[i];
    }
}

int marv_sim_batch_run(const marv_sim_scenario *sc, const marv_sim_observer *obs,
                       marv_sim_result *res, char *err, size_t errlen)
{
    static const marv_sim_observer no_obs = {NULL, NULL, NULL, NULL, 0.0};
    marv_sim_plant pl;
    marv_sim_plant_params pp;
    marv_sim_sensor_params sp;
    marv_sim_sensors sens;
    marv_sim_measurement meas;
    marv_sim_plant_output po;
    marv_mission_params mp;
    marv_controller_config cfg;
    marv_controller ctrl;
    marv_controller_outputs out;
    marv_controller_inputs in;
    marv_sim_metrics met;
    marv_sim_hitch_faults hfaults;
    marv_pose tractor;
    marv_real gamma0[MARV_MAX_TRAILERS + 1];
    uint32_t ticks0[2], hitch0[MARV_MAX_TRAILERS + 1];
    double state_period, next_state, rk4_dt, dt_c;
    long k, n_steps, sub, n_sub;
    int rc, i, n, prev_forward = 0, hitch_valid = 1;
    double sum_scale = 0.0;
    long n_scale = 0;
    char msg[320];

    if (sc == NULL || res == NULL) {
        return fail(err, errlen, MARV_E_NULL, "internal: NULL argument");
    }
    if (obs == NULL) {
        obs = &no_obs;
    }
    memset(res, 0, sizeof(*res));
    n = sc->mission.vehicle.n_trailers;

    /* the controller: configured from the mission only, like on the robot */
    rc = marv_sim_mission_config(sc, &mp, &cfg, err, errlen);
    if (rc != MARV_OK) {
        return rc;
    }
    if (marv_sim_faults_check(&sc->faults, 0, n, msg, sizeof(msg)) != 0) {
        return fail(err, errlen, MARV_SIM_BATCH_E_CONFIG, msg);
    }
    if (sc->sensors == MARV_SIM_SENSORS_IDEAL) {
        for (i = 0; i < sc->faults.n; ++i) {
            if (sc->faults.f[i].kind == MARV_SIM_FK_HITCH || sc->faults.f[i].kind == MARV_SIM_FK_TICKS) {
                char spec[MARV_SIM_FAULT_SPEC_MAX];
                marv_sim_fault_format(&sc->faults.f[i], spec, sizeof(spec));
                snprintf(msg, sizeof(msg), "fault '%s': needs \"sensors\": \"encoders\" (the "
                                           "ideal sensor has no encoder counts)", spec);
                return fail(err, errlen, MARV_SIM_BATCH_E_CONFIG, msg);
            }
        }
    }
    if (marv_sim_scenario_plant_params(sc, &pp) != MARV_SIM_OK) {
        return fail(err, errlen, MARV_SIM_BATCH_E_PLANT, "plant: initialisation failed");
    }
    marv_sim_faults_apply_plant(&sc->faults, &pp); /* a plant that differs from the model */
    if (marv_sim_plant_init(&pl, &pp) != 0 || marv_sim_scenario_apply_initial(sc, &pl) != MARV_SIM_OK) {
        return fail(err, errlen, MARV_SIM_BATCH_E_PLANT, "plant: initialisation failed");
    }
    marv_sim_hitch_faults_init(&hfaults, &sc->faults);
    if (marv_sim_scenario_sensor_params(sc, &sp) != MARV_SIM_OK) {
        return fail(err, errlen, MARV_SIM_BATCH_E_PLANT, "sensors: initialisation failed");
    }
    marv_sim_faults_apply_sensors(&sc->faults, &sp);
    if (marv_sim_sensors_init(&sens, &sp) != MARV_SIM_OK ||
        marv_sim_sensors_sample(&sens, &pl, &meas) != MARV_SIM_OK) {
        return fail(err, errlen, MARV_SIM_BATCH_E_PLANT, "sensors: initialisation failed");
    }
    fault_sample(sc, &hfaults, &pl, &meas, &hitch_valid);

    /* the controller starts from the mission's known start pose, which it computes itself
     * (the plant placed its chain on its own, in double precision) */
    rc = marv_mission_start_pose(&mp, &cfg, &tractor, gamma0);
    if (rc != MARV_OK) {
        snprintf(msg, sizeof(msg), "initial: rejected by the controller (code %d)", rc);
        return fail(err, errlen, MARV_SIM_BATCH_E_CONFIG, msg);
    }
    hitch0[0] = 0u;
    for (i = 1; i <= n; ++i) {
        hitch0[i] = meas.hitch_count[i];
    }
    ticks0[0] = meas.wheel_ticks[0];
    ticks0[1] = meas.wheel_ticks[1];
    if (sc->sensors == MARV_SIM_SENSORS_IDEAL) {
        rc = marv_controller_init(&ctrl, &cfg, 0u, &tractor, gamma0, NULL, NULL);
    } else {
        rc = marv_controller_init(&ctrl, &cfg, 0u, &tractor, gamma0, ticks0, hitch0);
    }
    if (rc == MARV_OK) {
        rc = marv_controller_start(&ctrl);
    }
    if (rc != MARV_OK) {
        snprintf(msg, sizeof(msg), "controller: initialisation rejected the scenario (code %d)", rc);
        return fail(err, errlen, MARV_SIM_BATCH_E_CONFIG, msg);
    }

    /* metrics from the TRUE state, with a path tracker of their own */
    if (marv_sim_metrics_init(&met, sc, &cfg.path, &cfg.tracker, &pl, res) != MARV_OK) {
        return fail(err, errlen, MARV_SIM_BATCH_E_CONFIG, "path: tracker initialisation failed");
    }

    dt_c = (double)cfg.period_ms * 0.001;
    rk4_dt = sc->rk4_dt_s;
    n_sub = lround(dt_c / rk4_dt);
    if (n_sub < 1) {
        n_sub = 1;
    }
    n_steps = (long)ceil(sc->mission.duration_s / dt_c - 1e-9);
    state_period = obs->state_period_s > 0.0 ? obs->state_period_s : 0.02;
    next_state = 0.0;

    if (obs->on_start != NULL) {
        obs->on_start(obs->ctx, sc);
    }
    for (k = 0; k < n_steps; ++k) {
        const uint32_t now_ms = (uint32_t)((uint64_t)k * cfg.period_ms);
        double u, w;
        marv_sim_step_info si;

        /* metrics at the control instant, from the true control point */
        marv_sim_metrics_path(&met, &pl, 0);
        marv_sim_plant_get_output(&pl, &po);
        if (pl.t + 1e-9 >= next_state) {
            if (obs->on_state != NULL) {
                obs->on_state(obs->ctx, &po);
            }
            next_state += state_period;
        }

        /* controller step with the sensor model's measurement */
        if (marv_sim_sensors_sample(&sens, &pl, &meas) != MARV_SIM_OK) {
            return fail(err, errlen, MARV_SIM_BATCH_E_PLANT, "sensors: sampling failed");
        }
        fault_sample(sc, &hfaults, &pl, &meas, &hitch_valid);
        fill_inputs(sc, &meas, &pl, now_ms, hitch_valid, &in);
        (void)marv_controller_step(&ctrl, now_ms, &in, &out);
        if (cfg.law == MARV_LAW_BEST && out.mode == MARV_MODE_FOLLOWING) {
            if (out.best_mode == (int)MARV_BEST_FORWARD) {
                res->forward_steps++;
                if (!prev_forward) {
                    res->recoveries++;
                }
            } else {
                sum_scale += marv_to_double(out.best_speed_scale);
                n_scale++;
            }
            prev_forward = out.best_mode == (int)MARV_BEST_FORWARD;
        }
        marv_sim_metrics_controller(&met, pl.t, (int)out.mode, out.faults, out.saturated,
                                    out.gains_active, marv_to_double(out.gains.K1),
                                    marv_to_double(out.gains.ku), marv_to_double(out.gains.kw));
        u = out.enable ? marv_to_double(out.u0_cmd) : 0.0;
        w = out.enable ? marv_to_double(out.w0_cmd) : 0.0;
        if (obs->on_control != NULL) {
            marv_sim_plant_saturate(&pl.p, u, w, &si.u_drive, &si.w_drive);
            si.t_s = pl.t;
            si.ctrl = &out;
            obs->on_control(obs->ctx, &si);
        }

        /* the plant over one control period, command held, RK4 steps one by one */
        for (sub = 0; sub < n_sub; ++sub) {
            rc = marv_sim_plant_step(&pl, u, w, rk4_dt);
            if (rc != MARV_SIM_OK) {
                snprintf(msg, sizeof(msg), "plant: %s at t = %.3f s", marv_sim_strerror(rc), pl.t);
                return fail(err, errlen, MARV_SIM_BATCH_E_PLANT, msg);
            }
            marv_sim_metrics_plant(&met, &pl, rk4_dt);
            if (pl.jackknifed) {
                break;
            }
            if (pl.t + 1e-9 >= next_state && sub + 1 < n_sub) {
                if (obs->on_state != NULL) {
                    marv_sim_plant_get_output(&pl, &po);
                    obs->on_state(obs->ctx, &po);
                }
                next_state += state_period;
            }
        }
        if (pl.jackknifed) {
            break;
        }
    }
    /* the final instant */
    res->mean_speed_scale = n_scale > 0 ? sum_scale / (double)n_scale : 0.0;
    marv_sim_metrics_finish(&met, &pl);
    if (obs->on_state != NULL) {
        marv_sim_plant_get_output(&pl, &po);
        obs->on_state(obs->ctx, &po);
    }
    return MARV_OK;
}

int marv_sim_result_summary(const marv_sim_result *r, char *buf, size_t n)
{
    char g[96];
    size_t used = 0;
    int i;
    g[0] = '\0';
    for (i = 0; i < r->n_trailers && used < sizeof(g); ++i) {
        int w = snprintf(g + used, sizeof(g) - used, "%s%.1f", i ? "/" : "", r->max_abs_gamma_deg[i]);
        if (w < 0) {
            break;
        }
        used += (size_t)w;
    }
    if (r->jackknife) {
        return snprintf(buf, n,
                        "%s [%s]: JACKKNIFE at %.1f s; max|gamma| %s deg; progress %.2f m; "
                        "cross-track final %.3f m",
                        r->name, r->method, r->jackknife_time_s, g, r->progress_m,
                        r->final_cross_track_m);
    }
    if (r->final_mode == MARV_MODE_FAULT) {
        return snprintf(buf, n,
                        "%s [%s]: no jackknife, but STOPPED by the supervisor (faults 0x%x) at "
                        "%.1f s of %.1f s; max|gamma| %s deg; progress %.2f m; cross-track final "
                        "%.3f m",
                        r->name, r->method, (unsigned)r->faults, r->fault_time_s, r->sim_time_s, g,
                        r->progress_m, r->final_cross_track_m);
    }
    return snprintf(buf, n,
                    "%s [%s]: no jackknife, %.1f s; max|gamma| %s deg; rms cross-track %.3f m "
                    "(final %.3f m); progress %.2f m%s",
                    r->name, r->method, r->sim_time_s, g, r->rms_cross_track_m,
                    r->final_cross_track_m, r->progress_m,
                    r->completed ? "" : "; NOT completed (progress below 70 % of speed x duration)");
}

static const char *mode_name(int m)
{
    switch (m) {
    case MARV_MODE_IDLE: return "idle";
    case MARV_MODE_FOLLOWING: return "following";
    case MARV_MODE_STOPPING: return "stopping";
    case MARV_MODE_DONE: return "done";
    case MARV_MODE_FAULT: return "fault";
    default: return "unknown";
    }
}

/* JSON-escape a name (names are validated printable, but be safe). */
static void json_str(char *dst, size_t n, const char *s)
{
    size_t o = 0;
    for (; *s != '\0' && o + 7 < n; ++s) {
        unsigned char c = (unsigned char)*s;
        if (c == '"' || c == '\\') {
            dst[o++] = '\\';
            dst[o++] = (char)c;
        } else if (c < 0x20) {
            o += (size_t)snprintf(dst + o, n - o, "\\u%04x", c);
        } else {
            dst[o++] = (char)c;
        }
    }
    dst[o] = '\0';
}

/* A JSON number with printf format fmt (fixed point: below 1e15 in magnitude, so that it fits
 * dst whole; beyond that in exponent form), or null when v is not finite (JSON has no
 * inf/nan; e.g. the gains' minimum of a run that never stepped). */
static const char *json_num(char *dst, size_t n, const char *fmt, double v)
{
    if (isfinite(v) && fabs(v) < 1e15) {
        (void)snprintf(dst, n, fmt, v);
    } else if (isfinite(v)) {
        (void)snprintf(dst, n, "%.9e", v);
    } else {
        (void)snprintf(dst, n, "null");
    }
    return dst;
}

int marv_sim_result_json(const marv_sim_result *r, char *buf, size_t n)
{
    char name[2 * MARV_SIM_SCENARIO_NAME_MAX + 8], g[160], jt[32], ft[32];
    char v[10][32];
    size_t used = 0;
    int i;
    json_str(name, sizeof(name), r->name);
    g[0] = '\0';
    for (i = 0; i < r->n_trailers && used < sizeof(g); ++i) {
        char one[32];
        int w = snprintf(g + used, sizeof(g) - used, "%s%s", i ? ", " : "",
                         json_num(one, sizeof(one), "%.4f", r->max_abs_gamma_deg[i]));
        if (w < 0) {
            break;
        }
        used += (size_t)w;
    }
    if (r->jackknife) {
        json_num(jt, sizeof(jt), "%.3f", r->jackknife_time_s);
    } else {
        snprintf(jt, sizeof(jt), "null");
    }
    if (r->fault_time_s >= 0.0) {
        json_num(ft, sizeof(ft), "%.3f", r->fault_time_s);
    } else {
        snprintf(ft, sizeof(ft), "null");
    }
    return snprintf(
        buf, n,
        "{\"name\": \"%s\", \"method\": \"%s\", \"jackknife\": %s, \"jackknife_time_s\": %s, "
        "\"max_abs_gamma_deg\": [%s], \"rms_cross_track_m\": %s, \"final_cross_track_m\": %s, "
        "\"progress_m\": %s, \"sim_time_s\": %s, "
        "\"max_cross_track_m\": %s, \"final_mode\": \"%s\", \"faults\": %u, "
        "\"fault_time_s\": %s, \"control_steps\": %u, \"saturated_steps\": %u, "
        "\"gain_active_steps\": %u, \"min_K1\": %s, \"min_ku\": %s, \"min_kw\": %s, "
        "\"mean_abs_u0_mps\": %s, \"completed\": %s, \"forward_steps\": %u, "
        "\"recoveries\": %u, \"mean_speed_scale\": %s, \"core\": \"%s\"}",
        name, r->method, r->jackknife ? "true" : "false", jt, g,
        json_num(v[0], sizeof(v[0]), "%.6f", r->rms_cross_track_m),
        json_num(v[1], sizeof(v[1]), "%.6f", r->final_cross_track_m),
        json_num(v[2], sizeof(v[2]), "%.4f", r->progress_m),
        json_num(v[3], sizeof(v[3]), "%.3f", r->sim_time_s),
        json_num(v[4], sizeof(v[4]), "%.6f", r->max_cross_track_m),
        mode_name(r->final_mode), (unsigned)r->faults, ft,
        (unsigned)r->control_steps, (unsigned)r->saturated_steps, (unsigned)r->gain_active_steps,
        json_num(v[5], sizeof(v[5]), "%.5f", r->min_K1),
        json_num(v[6], sizeof(v[6]), "%.5f", r->min_ku),
        json_num(v[7], sizeof(v[7]), "%.5f", r->min_kw),
        json_num(v[8], sizeof(v[8]), "%.5f", r->mean_abs_u0_mps), r->completed ? "true" : "false",
        (unsigned)r->forward_steps, (unsigned)r->recoveries,
        json_num(v[9], sizeof(v[9]), "%.4f", r->mean_speed_scale), MARV_SIM_CORE_NAME);
}
