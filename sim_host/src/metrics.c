/* Run metrics shared by batch and live mode. See marv_sim/batch.h. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "marv/marv_math.h"

#include "marv_sim/batch.h"

int marv_sim_metrics_init(marv_sim_metrics *m, const marv_sim_scenario *sc, const marv_path *path,
                          const marv_path_tracker_config *tcfg, const marv_sim_plant *pl,
                          marv_sim_result *res)
{
    marv_sim_plant_output po;
    marv_path_result pr;
    const marv_mission_method_info *mi = marv_mission_method_info_get(sc->mission.method);
    int i;
    memset(m, 0, sizeof(*m));
    memset(res, 0, sizeof(*res));
    m->res = res;
    m->path = *path;
    m->duration_s = sc->mission.duration_s;
    m->speed_mps = sc->mission.speed_mps;
    snprintf(res->name, sizeof(res->name), "%s", sc->mission.name);
    res->method = mi != NULL ? mi->name : "unknown";
    res->n_trailers = pl->p.n_trailers;
    res->fault_time_s = -1.0;
    res->min_K1 = res->min_ku = res->min_kw = INFINITY;
    marv_sim_plant_get_output(pl, &po);
    if (marv_path_tracker_init(&m->trk, &m->path, tcfg, marv_from_double(po.xc), marv_from_double(po.yc),
                               &pr) != MARV_OK) {
        return MARV_SIM_BATCH_E_CONFIG;
    }
    for (i = 1; i <= pl->p.n_trailers; ++i) {
        res->max_abs_gamma_deg[i - 1] = fabs(po.gamma[i]) * MARV_SIM_RAD2DEG;
    }
    m->t0 = pl->t;
    return MARV_OK;
}

void marv_sim_metrics_path(marv_sim_metrics *m, const marv_sim_plant *pl, int final)
{
    marv_sim_plant_output po;
    marv_path_result pr;
    marv_sim_result *res = m->res;
    marv_sim_plant_get_output(pl, &po);
    if (marv_path_track(&m->trk, &m->path, marv_from_double(po.xc), marv_from_double(po.yc), &pr) != MARV_OK) {
        return;
    }
    res->final_cross_track_m = marv_to_double(pr.distance);
    res->progress_m = marv_to_double(pr.progress);
    if (marv_to_double(pr.distance) > res->max_cross_track_m) {
        res->max_cross_track_m = marv_to_double(pr.distance);
    }
    if (!final && pl->t - m->t0 >= 0.5 * m->duration_s - 1e-9) {
        m->sum_sq += marv_to_double(pr.distance) * marv_to_double(pr.distance);
        m->n_sq++;
    }
}

void marv_sim_metrics_plant(marv_sim_metrics *m, const marv_sim_plant *pl, double dt)
{
    int i;
    m->sum_abs_u_dt += fabs(pl->s.u0) * dt;
    for (i = 1; i <= pl->p.n_trailers; ++i) {
        const double g = fabs(pl->s.gamma[i]) * MARV_SIM_RAD2DEG;
        if (g > m->res->max_abs_gamma_deg[i - 1]) {
            m->res->max_abs_gamma_deg[i - 1] = g;
        }
    }
}

void marv_sim_metrics_controller(marv_sim_metrics *m, double t, int mode, uint32_t faults,
                                 int saturated, int gains_active, double K1, double ku, double kw)
{
    marv_sim_result *res = m->res;
    res->control_steps++;
    res->final_mode = mode;
    res->faults = faults;
    if (mode == MARV_MODE_FAULT && res->fault_time_s < 0.0) {
        res->fault_time_s = t - m->t0;
    }
    if (saturated) {
        res->saturated_steps++;
    }
    if (gains_active) {
        res->gain_active_steps++;
    }
    if (mode == MARV_MODE_FOLLOWING) {
        if (K1 < res->min_K1) res->min_K1 = K1;
        if (ku < res->min_ku) res->min_ku = ku;
        if (kw < res->min_kw) res->min_kw = kw;
    }
}

void marv_sim_metrics_finish(marv_sim_metrics *m, const marv_sim_plant *pl)
{
    marv_sim_result *res = m->res;
    const double elapsed = pl->t - m->t0;
    marv_sim_metrics_path(m, pl, 1);
    res->jackknife = pl->jackknifed;
    res->jackknife_time_s = pl->jackknifed ? pl->jackknife_time - m->t0 : 0.0;
    res->sim_time_s = pl->jackknifed ? pl->jackknife_time - m->t0 : elapsed;
    res->rms_cross_track_m = m->n_sq > 0 ? sqrt(m->sum_sq / (double)m->n_sq) : res->final_cross_track_m;
    if (res->min_K1 == INFINITY) {
        res->min_K1 = res->min_ku = res->min_kw = 0.0;
    }
    res->mean_abs_u0_mps = elapsed > 0.0 ? m->sum_abs_u_dt / elapsed : 0.0;
    res->completed = marv_sim_result_completed(res->jackknife, res->final_mode, res->progress_m,
                                               m->speed_mps, m->duration_s);
}

int marv_sim_result_completed(int jackknife, int final_mode, double progress_m, double speed_mps,
                              double duration_s)
{
    double along;
    if (jackknife || final_mode == MARV_MODE_FAULT) {
        return 0;
    }
    if (!isfinite(speed_mps) || !isfinite(duration_s) || !isfinite(progress_m) ||
        speed_mps == 0.0 || duration_s <= 0.0) {
        return 0;
    }
    /* the progress in the direction the speed's sign gives: negative when the run went the
     * wrong way along the path */
    along = speed_mps > 0.0 ? progress_m : -progress_m;
    return along >= MARV_SIM_COMPLETED_FRACTION * fabs(speed_mps) * duration_s;
}
