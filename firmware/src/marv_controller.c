/* The complete controller step. See marv_controller.h for the order of operations. */
#include "marv/marv_controller.h"
#include "marv_chain_trusted.h"

#include <stddef.h>
#include <string.h>

#include "marv/marv_math.h"

/* dyn.dt must equal period_ms / 1000 within this. Fixed point: 1e-6 is 0 in Q16.16, so 2 LSB
 * (3.1e-5 s) for a dt rounded elsewhere (ms_to_s() and a rounded literal agree to 0 LSB). */
#if MARV_FIXED
#define PERIOD_TOL_S MARV_R(3.0517578125e-5)
#else
#define PERIOD_TOL_S MARV_R(1e-6)
#endif

/* Milliseconds as seconds, ms * 0.001. */
static marv_real ms_to_s(uint32_t ms)
{
#if MARV_FIXED
    /* MARV_R(0.001) is 66 LSB (0.7 % off): the ratio ms / 1000, rounded once (0.5 LSB), whole
     * seconds apart so that ms above 32767 does not saturate (it does beyond the range, 32767 s) */
    return marv_add(marv_from_int((int32_t)(ms / 1000u)),
                    marv_div(marv_from_int((int32_t)(ms % 1000u)), MARV_R(1000.0), MARV_R(0.0)));
#else
    /* C's conversion of the uint32_t (validate_config() sees any period_ms; marv_from_int takes
     * an int32_t): float only, a marv_from_u32 for marv_math.h */
    return marv_mul((marv_real)ms, MARV_R(0.001));
#endif
}

int marv_controller_default_config(marv_controller_config *cfg)
{
    int rc;
    if (cfg == NULL) {
        return MARV_E_NULL;
    }
    (void)memset(cfg, 0, sizeof(*cfg));
    rc = marv_chain_default_params(&cfg->chain);
    if (rc != MARV_OK) {
        return rc;
    }
    rc = marv_path_init_lemniscate(&cfg->path, MARV_R(2.0));
    if (rc != MARV_OK) {
        return rc;
    }
    marv_path_tracker_default_config(&cfg->tracker);
    cfg->speed_mps = MARV_R(-0.35);
    cfg->law = MARV_LAW_PAPER;
    (void)marv_best_default_params(&cfg->best);
    cfg->drive = MARV_DRIVE_AUTO;
    rc = marv_dyn_default_params(&cfg->dyn);
    if (rc != MARV_OK) {
        return rc;
    }
    cfg->use_dynamic = 1;
    rc = marv_gains_default_params(&cfg->gains, cfg->chain.n_trailers);
    if (rc != MARV_OK) {
        return rc;
    }
    cfg->gains.method = MARV_GAINS_PAPER;
    marv_supervisor_default_params(&cfg->sup);
    marv_estimator_default_params(&cfg->est);
    cfg->est.n_hitches = (uint32_t)cfg->chain.n_trailers;
    cfg->est.wheel_radius_m = cfg->chain.wheel_radius_m;
    cfg->est.track_width_m = cfg->chain.track_m;
    cfg->period_ms = 100u;
    return MARV_OK;
}

/* Safe output: zero command, drive disabled, mode/faults copied from the supervisor. */
static void safe_output(const marv_controller *c, marv_controller_outputs *out)
{
    (void)memset(out, 0, sizeof(*out));
    if (c != NULL) {
        out->mode = c->sup.mode;
        out->faults = c->sup.faults;
        out->gains = c->gains.g;
        out->est = c->est.st;
    } else {
        out->mode = MARV_MODE_FAULT;
        out->faults = MARV_FAULT_INTERNAL;
    }
}

static int validate_config(const marv_controller_config *cfg)
{
    int rc;
    marv_real period_s;
    rc = marv_chain_validate(&cfg->chain);
    if (rc != MARV_OK) {
        return rc;
    }
    if (cfg->path.type == MARV_PATH_NONE) {
        return MARV_CTRL_E_PATH;
    }
    if (!marv_isfinite(cfg->speed_mps) || marv_eq(cfg->speed_mps, MARV_R(0.0)) ||
        marv_gt(marv_fabs(cfg->speed_mps), MARV_R(2.0))) {
        return MARV_CTRL_E_SPEED;
    }
    if (cfg->drive != MARV_DRIVE_AUTO && cfg->drive != MARV_DRIVE_REVERSE &&
        cfg->drive != MARV_DRIVE_FORWARD) {
        return MARV_CTRL_E_DRIVE;
    }
    if (cfg->use_dynamic != 0 && cfg->use_dynamic != 1) {
        return MARV_CTRL_E_USE_DYN;
    }
    if (cfg->gain_input != MARV_GAIN_INPUT_KINEMATIC && cfg->gain_input != MARV_GAIN_INPUT_COMMAND) {
        return MARV_CTRL_E_GAIN_INPUT;
    }
    if (cfg->law != MARV_LAW_PAPER && cfg->law != MARV_LAW_BEST) {
        return MARV_CTRL_E_LAW;
    }
    if (cfg->law == MARV_LAW_BEST) {
        rc = marv_best_validate(&cfg->best);
        if (rc != MARV_OK) {
            return rc;
        }
    }
    rc = marv_dyn_validate(&cfg->dyn);
    if (rc != MARV_OK) {
        return rc;
    }
    rc = marv_gains_validate(&cfg->gains);
    if (rc != MARV_OK) {
        return rc;
    }
    rc = marv_estimator_check_params(&cfg->est);
    if (rc != MARV_OK) {
        return rc;
    }
    if (cfg->period_ms == 0u || cfg->sup.period_ms != cfg->period_ms) {
        return MARV_CTRL_E_PERIOD;
    }
    period_s = ms_to_s(cfg->period_ms);
    if (marv_gt(marv_fabs(marv_sub(cfg->dyn.dt, period_s)), PERIOD_TOL_S)) {
        return MARV_CTRL_E_PERIOD;
    }
    if (cfg->gains.n_trailers != cfg->chain.n_trailers ||
        cfg->est.n_hitches != (uint32_t)cfg->chain.n_trailers) {
        return MARV_CTRL_E_N;
    }
    return MARV_OK;
}

MARV_COLD int marv_controller_init(marv_controller *c, const marv_controller_config *cfg, uint32_t now_ms,
                         const marv_pose *tractor, const marv_real gamma[],
                         const uint32_t init_ticks[2], const uint32_t init_hitch[])
{
    int rc;
    int i;
    if (c == NULL || cfg == NULL || tractor == NULL) {
        return MARV_E_NULL;
    }
    (void)memset(c, 0, sizeof(*c));
    rc = validate_config(cfg);
    if (rc != MARV_OK) {
        return rc;
    }
    if (!marv_isfinite(tractor->x) || !marv_isfinite(tractor->y) || !marv_isfinite(tractor->psi)) {
        return MARV_CTRL_E_START;
    }
    if (gamma != NULL) {
        for (i = 1; i <= cfg->chain.n_trailers; ++i) {
            if (!marv_isfinite(gamma[i])) {
                return MARV_CTRL_E_START;
            }
        }
    }
    c->cfg = *cfg;
    if (init_ticks != NULL && init_hitch != NULL) {
        c->last_ticks[0] = init_ticks[0];
        c->last_ticks[1] = init_ticks[1];
        for (i = 1; i <= cfg->chain.n_trailers; ++i) {
            c->last_hitch[i] = init_hitch[i];
        }
        rc = marv_estimator_init(&c->est, &cfg->est, now_ms, tractor->x, tractor->y, tractor->psi,
                                 init_ticks[0], init_ticks[1], &init_hitch[1]);
    } else {
        rc = marv_estimator_init_ideal(&c->est, &cfg->est, now_ms, tractor->x, tractor->y,
                                       tractor->psi, gamma != NULL ? &gamma[1] : NULL);
    }
    if (rc != MARV_OK) {
        return rc;
    }
    rc = marv_dyn_init(&c->dyn, &cfg->dyn);
    if (rc != MARV_OK) {
        return rc;
    }
    rc = marv_gains_init(&c->gains, &cfg->gains);
    if (rc != MARV_OK) {
        return rc;
    }
    rc = marv_supervisor_init(&c->sup, &cfg->sup);
    if (rc != MARV_OK) {
        return rc;
    }
    /* The control point is at the rear (alpha = pi) when reversing; ahead (alpha = 0) forwards.
     * The drive is given, or (AUTO) follows the sign of the speed. */
    c->kin.K1 = cfg->gains.K1;
    c->kin.K2 = cfg->gains.K2;
    c->kin.b = cfg->chain.b;
    if (cfg->drive == MARV_DRIVE_REVERSE) {
        c->kin.alpha = MARV_PI;
    } else if (cfg->drive == MARV_DRIVE_FORWARD) {
        c->kin.alpha = MARV_R(0.0);
    } else {
        c->kin.alpha = marv_lt(cfg->speed_mps, MARV_R(0.0)) ? MARV_PI : MARV_R(0.0);
    }
    rc = marv_kin_validate(&c->kin);
    if (rc != MARV_OK) {
        return rc;
    }
    if (cfg->law == MARV_LAW_BEST) {
        rc = marv_best_init(&c->best, &cfg->best);
        if (rc != MARV_OK) {
            return rc;
        }
    }
    c->ready = 1;
    return MARV_OK;
}

int marv_controller_start(marv_controller *c)
{
    if (c == NULL) {
        return MARV_E_NULL;
    }
    if (!c->ready) {
        return MARV_CTRL_E_NOT_INIT;
    }
    return marv_supervisor_start(&c->sup);
}

void marv_controller_request_stop(marv_controller *c)
{
    if (c != NULL && c->ready) {
        marv_supervisor_request_stop(&c->sup);
    }
}

void marv_controller_trip(marv_controller *c, uint32_t faults)
{
    if (c != NULL && c->ready) {
        marv_supervisor_trip(&c->sup, faults);
    }
}

/* Step 1: feed the estimator. Returns MARV_OK or the estimator's code. */
static int update_estimate(marv_controller *c, uint32_t now_ms, const marv_controller_inputs *in)
{
    int rc = MARV_OK;
    if (in->ideal != 0) {
        if (!marv_isfinite(in->u0) || !marv_isfinite(in->w0)) {
            return MARV_E_NONFINITE;
        }
        rc = marv_estimator_set_ideal(&c->est, now_ms, in->x0, in->y0, in->psi0, &in->gamma[1]);
        if (rc == MARV_OK) {
            /* The ideal sensor measures the velocities exactly (the paper's simulation). */
            c->est.st.u0 = in->u0;
            c->est.st.omega0 = in->w0;
            c->est.st.psi_dot[0] = in->w0;
            c->have_wheel = 1;
            c->have_hitch = 1;
            c->wheel_time_ms = now_ms;
            c->hitch_time_ms = now_ms;
        }
        return rc;
    }
    if (in->have_wheel || in->have_hitch) {
        /* The estimator takes both together; a missing half repeats the last known counts. */
        if (in->have_wheel != 0) {
            c->last_ticks[0] = in->left_ticks;
            c->last_ticks[1] = in->right_ticks;
        }
        if (in->have_hitch != 0) {
            int i;
            for (i = 1; i <= c->cfg.chain.n_trailers; ++i) {
                c->last_hitch[i] = in->hitch_counts[i];
            }
        }
        /* Velocities come from tick differences over the time between the odometry samples
         * themselves (not between control steps, which may sample frames of different age);
         * a hitch-only update reuses the last odometry time, so velocities are kept. */
        rc = marv_estimator_update(&c->est, in->have_wheel ? in->wheel_time_ms : c->wheel_time_ms,
                                   c->last_ticks[0], c->last_ticks[1], &c->last_hitch[1]);
        if (rc == MARV_OK) {
            if (in->have_wheel != 0) {
                c->have_wheel = 1;
                c->wheel_time_ms = in->wheel_time_ms;
            }
            if (in->have_hitch != 0) {
                c->have_hitch = 1;
                c->hitch_time_ms = in->hitch_time_ms;
            }
        }
    }
    return rc;
}

#define RESIDUAL_RATE MARV_R(1.0)    /* 1 / tau, tau = 1 s: forgetting time of hitch residuals */
#define RESIDUAL_GAP_MS 500u         /* a longer gap between hitch samples restarts them */

/* Step 2a: the hitch residuals with the newest hitch sample (marv_controller.h). */
static void update_residuals(marv_controller *c, const marv_est_state *st, int ideal)
{
    const int n = c->cfg.chain.n_trailers;
    marv_real gm[MARV_MAX_TRAILERS + 1];
    marv_real dg[MARV_MAX_TRAILERS + 1];
    marv_real dt;
    marv_real keep;
    marv_chain_vel v;
    uint32_t el;
    int i;
    if (ideal || !c->have_hitch || !c->have_wheel) {
        return; /* the exact state has no encoder to check (and instant, not mean, speeds) */
    }
    if (c->res_have && c->hitch_time_ms == c->res_ms) {
        return; /* no new hitch sample */
    }
    el = marv_elapsed_ms(c->hitch_time_ms, c->res_ms);
    if (!c->res_have || el == 0u || el > RESIDUAL_GAP_MS) {
        for (i = 0; i <= MARV_MAX_TRAILERS; ++i) {
            c->res_gamma[i] = i <= n ? st->gamma[i] : MARV_R(0.0);
            c->res[i] = MARV_R(0.0);
        }
        c->res_ms = c->hitch_time_ms;
        c->res_have = 1;
        return;
    }
    dt = ms_to_s(el); /* el <= RESIDUAL_GAP_MS */
    gm[0] = MARV_R(0.0);
    dg[0] = MARV_R(0.0);
    for (i = 1; i <= n; ++i) {
        dg[i] = marv_wrap_angle(marv_sub(st->gamma[i], c->res_gamma[i]));
        gm[i] = marv_add(c->res_gamma[i], marv_mul(MARV_R(0.5), dg[i]));
    }
    keep = marv_sub(MARV_R(1.0), marv_mul(dt, RESIDUAL_RATE)); /* 1 - dt / tau */
    if (marv_lt(keep, MARV_R(0.0))) {
        keep = MARV_R(0.0);
    }
    if (marv_chain_vel_forward_trusted(&c->cfg.chain, gm, st->u0, st->omega0, &v) == MARV_OK) {
        for (i = 1; i <= n; ++i) {
            c->res[i] = marv_sub(marv_add(marv_mul(keep, c->res[i]), dg[i]),
                                 marv_mul(marv_sub(v.w[i - 1], v.w[i]), dt));
        }
    }
    for (i = 1; i <= n; ++i) {
        c->res_gamma[i] = st->gamma[i];
    }
    c->res_ms = c->hitch_time_ms;
}

int marv_controller_step(marv_controller *c, uint32_t now_ms, const marv_controller_inputs *in,
                         marv_controller_outputs *out)
{
    marv_supervisor_inputs si;
    const marv_est_state *st;
    marv_chain_poses poses;
    marv_path_result pr;
    marv_kin_input ki;
    marv_kin_output ko;
    marv_dyn_output dyo;
    marv_gain_set gs;
    marv_real u_cmd;
    marv_real w_cmd;
    marv_real u0k;
    marv_real w0k;
    marv_real speed;
    uint32_t faults;
    int rc;
    int i;
    int n;
    marv_pose tractor;

    if (out == NULL) {
        return MARV_E_NULL;
    }
    if (c == NULL || in == NULL) {
        safe_output(NULL, out);
        return MARV_E_NULL;
    }
    if (!c->ready) {
        safe_output(NULL, out);
        return MARV_CTRL_E_NOT_INIT;
    }
    n = c->cfg.chain.n_trailers;

    /* 1. estimate */
    rc = update_estimate(c, now_ms, in);
    if (rc != MARV_OK) {
        marv_supervisor_trip(&c->sup, rc == MARV_E_NONFINITE ? MARV_FAULT_NONFINITE
                                                              : MARV_FAULT_ESTIMATOR);
        safe_output(c, out);
        return rc;
    }
    st = marv_estimator_state(&c->est);

    /* 2. supervise */
    update_residuals(c, st, in->ideal);
    si.n_trailers = n;
    si.gamma[0] = MARV_R(0.0);
    si.gamma_dot[0] = MARV_R(0.0);
    si.hitch_residual[0] = MARV_R(0.0);
    for (i = 1; i <= n; ++i) {
        si.gamma[i] = st->gamma[i];
        si.gamma_dot[i] = marv_sub(st->psi_dot[i - 1], st->psi_dot[i]);
        si.hitch_residual[i] = c->res[i];
    }
    for (i = n + 1; i <= MARV_MAX_TRAILERS; ++i) {
        si.gamma[i] = MARV_R(0.0);
        si.gamma_dot[i] = MARV_R(0.0);
        si.hitch_residual[i] = MARV_R(0.0);
    }
    si.u0 = st->u0;
    si.w0 = st->omega0;
    si.wheel_time_ms = c->wheel_time_ms;
    si.hitch_time_ms = c->hitch_time_ms;
    si.have_wheel = c->have_wheel;
    si.have_hitch = c->have_hitch;
    faults = marv_supervisor_check(&c->sup, now_ms, &si);

    safe_output(c, out);
    if (faults != MARV_FAULT_NONE || !marv_supervisor_enabled(&c->sup)) {
        marv_dyn_reset(&c->dyn);
        c->last_w0_cmd = MARV_R(0.0);
        return faults != MARV_FAULT_NONE ? MARV_E_RANGE : MARV_OK;
    }

    /* 3. geometry and path (also while STOPPING, for logging) */
    tractor.x = st->x;
    tractor.y = st->y;
    tractor.psi = st->psi[0];
    rc = marv_chain_poses_from_tractor_trusted(&c->cfg.chain, &tractor, st->gamma, c->kin.alpha, &poses);
    if (rc == MARV_OK) {
        if (!c->tracking) {
            rc = marv_path_tracker_init(&c->tracker, &c->cfg.path, &c->cfg.tracker, poses.xc,
                                        poses.yc, &pr);
            c->tracking = (rc == MARV_OK);
        } else {
            rc = marv_path_track(&c->tracker, &c->cfg.path, poses.xc, poses.yc, &pr);
        }
    }
    if (rc != MARV_OK) {
        marv_supervisor_trip(&c->sup, MARV_FAULT_INTERNAL);
        safe_output(c, out);
        return rc;
    }
    out->xc = poses.xc;
    out->yc = poses.yc;
    out->xd = pr.pt.x;
    out->yd = pr.pt.y;
    out->path_t = pr.t;
    out->cross_track_m = pr.cross_track;
    out->progress_m = pr.progress;

    if (!marv_supervisor_following(&c->sup)) {
        /* STOPPING: zero command with the drive enabled until the tractor stands still. */
        out->enable = 1;
        marv_dyn_reset(&c->dyn);
        c->last_w0_cmd = MARV_R(0.0);
        return MARV_OK;
    }

    /* 4. gain adjustment, eqs (26)-(28), from the previous step's omega0ref and the measured
     *    heading rates */
    rc = marv_gains_update(&c->gains, c->last_w0_cmd, st->psi_dot, &gs);
    if (rc != MARV_OK) {
        marv_supervisor_trip(&c->sup, MARV_FAULT_NONFINITE);
        safe_output(c, out);
        return rc;
    }
    c->kin.K1 = gs.K1;
    c->kin.K2 = gs.K2;

    /* 5. kinematic law at the control point, eqs (15)-(20); desired velocity = speed * T */
    speed = c->cfg.speed_mps;
    ki.xc = poses.xc;
    ki.yc = poses.yc;
    ki.psi_N = poses.elem[n].psi;
    ki.xd = pr.pt.x;
    ki.yd = pr.pt.y;
    ki.xd_dot = marv_mul(speed, pr.pt.tx);
    ki.yd_dot = marv_mul(speed, pr.pt.ty);
    if ((pr.end < 0 && marv_lt(speed, MARV_R(0.0))) ||
        (pr.end > 0 && marv_gt(speed, MARV_R(0.0)))) {
        /* at the end of an open path that the motion leads to: hold the end point (at the
         * other end, e.g. starting on the first waypoint with a positive speed, keep going) */
        ki.xd_dot = MARV_R(0.0);
        ki.yd_dot = MARV_R(0.0);
    }
    if (c->cfg.law == MARV_LAW_BEST && marv_gt(c->kin.alpha, MARV_R(0.0))) {
        /* the method `best` (reversing): path following with the margin schedule, or the
         * forward recovery; it gives the tractor's kinematic references itself */
        marv_best_input bi;
        marv_best_output bo;
        bi.point_valid = marv_kin_law(&c->kin, &ki, &ko) == MARV_OK;
        bi.point_uN = ko.u_N_ref;
        bi.point_wN = ko.w_N_ref;
        bi.chain = &c->cfg.chain;
        bi.gamma = st->gamma;
        bi.psi0 = st->psi[0];
        bi.psiN = poses.elem[n].psi;
        bi.tx = pr.pt.tx;
        bi.ty = pr.pt.ty;
        bi.kappa = pr.pt.kappa;
        bi.cross_track = pr.cross_track;
        bi.speed = speed;
        bi.u_max = c->cfg.sup.u_max_mps;
        bi.w_max = c->cfg.sup.w_max_rps;
        bi.jackknife_limit = c->cfg.sup.jackknife_limit_rad;
        bi.dt = ms_to_s(c->cfg.period_ms);
        bi.hold = (marv_eq(ki.xd_dot, MARV_R(0.0)) && marv_eq(ki.yd_dot, MARV_R(0.0)));
        rc = marv_best_step(&c->best, &bi, &bo);
        u0k = bo.u0;
        w0k = bo.w0;
        ko.u_N_ref = bo.uN;
        ko.w_N_ref = bo.wN;
        out->best_mode = (int)bo.mode;
        out->best_margin = bo.margin;
        out->best_speed_scale = bo.speed_scale;
        out->best_heading_error = bo.heading_error;
    } else {
        rc = marv_kin_law(&c->kin, &ki, &ko);
        if (rc == MARV_OK) {
            /* eqs (8)-(11): hand the last trailer's reference down the chain to the tractor */
            rc = marv_kin_to_tractor_trusted(&c->cfg.chain, st->gamma, ko.u_N_ref, ko.w_N_ref, &u0k,
                                     &w0k, NULL);
        }
    }
    if (rc == MARV_OK) {
        if (c->cfg.use_dynamic != 0) {
            /* eqs (21)-(25) */
            rc = marv_dyn_step(&c->dyn, u0k, w0k, st->u0, st->omega0, gs.ku, gs.kw, &dyo);
            u_cmd = dyo.u0_ref;
            w_cmd = dyo.w0_ref;
        } else {
            u_cmd = u0k;
            w_cmd = w0k;
        }
    }
    if (rc != MARV_OK || !marv_isfinite(u_cmd) || !marv_isfinite(w_cmd)) {
        marv_supervisor_trip(&c->sup, MARV_FAULT_INTERNAL);
        safe_output(c, out);
        return rc != MARV_OK ? rc : MARV_E_NONFINITE;
    }

    /* 6. saturation and wheel speeds */
    out->saturated = marv_supervisor_saturate(&c->sup, &u_cmd, &w_cmd);
    if (c->cfg.law == MARV_LAW_BEST) {
        /* best keeps the curvature when the drive's limits bind (a drive that clips u and w
         * apart turns the chain tighter or wider than asked) */
        marv_real k = MARV_R(1.0);
        if (marv_gt(marv_fabs(u_cmd), c->cfg.sup.u_max_mps)) {
            k = marv_min(k, marv_div(c->cfg.sup.u_max_mps, marv_fabs(u_cmd), MARV_R(1.0)));
        }
        if (marv_gt(marv_fabs(w_cmd), c->cfg.sup.w_max_rps)) {
            k = marv_min(k, marv_div(c->cfg.sup.w_max_rps, marv_fabs(w_cmd), MARV_R(1.0)));
        }
        if (marv_lt(k, MARV_R(1.0))) {
            u_cmd = marv_mul(u_cmd, k);
            w_cmd = marv_mul(w_cmd, k);
            out->saturated = 1;
        }
    }
    rc = marv_chain_diff_to_wheels_trusted(&c->cfg.chain, u_cmd, w_cmd, &out->v_left_mps,
                                   &out->v_right_mps);
    if (rc != MARV_OK) {
        marv_supervisor_trip(&c->sup, MARV_FAULT_INTERNAL);
        safe_output(c, out);
        return rc;
    }
    /* the omega0ref that feeds eqs (26)-(28) at the next step (see gain_input) */
    c->last_w0_cmd = (c->cfg.gain_input == MARV_GAIN_INPUT_COMMAND) ? w_cmd : w0k;
    out->enable = 1;
    out->u0_cmd = u_cmd;
    out->w0_cmd = w_cmd;
    out->u0_ref_k = u0k;
    out->w0_ref_k = w0k;
    out->uN_ref = ko.u_N_ref;
    out->wN_ref = ko.w_N_ref;
    out->gains = gs;
    out->gains_active = c->gains.active;
    return MARV_OK;
}
