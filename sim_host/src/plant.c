/* Plant simulator: see marv_sim/plant.h for the model. Double precision throughout. */
#include "marv_sim/plant.h"

#include <math.h>
#include <string.h>

/* Maximum number of RK4 sub-steps one marv_sim_plant_step() may take. */
#define MAX_SUBSTEPS 1000000.0

static int finite_d(double v) { return isfinite(v) ? 1 : 0; }

void marv_sim_plant_params_default_n(marv_sim_plant_params *p, int n)
{
    int i;
    if (p == NULL) {
        return;
    }
    memset(p, 0, sizeof(*p));
    if (n < 1) {
        n = 1;
    }
    if (n > MARV_SIM_MAX_TRAILERS) {
        n = MARV_SIM_MAX_TRAILERS;
    }
    p->n_trailers = n;
    /* Eq. 13 of the paper. */
    p->theta[0] = 0.23882;
    p->theta[1] = 0.23938;
    p->theta[2] = 0.0038418;
    p->theta[3] = 0.9435;
    p->theta[4] = -0.007849;
    p->theta[5] = 0.92249;
    for (i = 1; i <= n; ++i) {
        p->L[i] = 0.455;
    }
    p->Lh[0] = 0.30;
    for (i = 1; i < n; ++i) {
        p->Lh[i] = 0.28;
    }
    p->b = 0.20;
    p->track = 0.33;
    p->wheel_radius = 0.0975;
    p->u_limit_enabled = 1;
    p->u_limit = 0.75;
    p->w_limit_enabled = 1;
    p->w_limit = 100.0 * MARV_SIM_DEG2RAD;
    p->rk4_dt = 0.001;
    p->jackknife_threshold = 90.0 * MARV_SIM_DEG2RAD;
}

void marv_sim_plant_params_default(marv_sim_plant_params *p)
{
    marv_sim_plant_params_default_n(p, 2);
}

int marv_sim_plant_params_validate(const marv_sim_plant_params *p)
{
    int i;
    if (p == NULL) {
        return MARV_SIM_E_NULL;
    }
    if (p->n_trailers < 1 || p->n_trailers > MARV_SIM_MAX_TRAILERS) {
        return MARV_SIM_E_N_TRAILERS;
    }
    for (i = 0; i < 6; ++i) {
        if (!finite_d(p->theta[i])) {
            return MARV_SIM_E_THETA;
        }
    }
    if (!(p->theta[0] > 0.0) || !(p->theta[1] > 0.0)) {
        return MARV_SIM_E_THETA;
    }
    for (i = 1; i <= p->n_trailers; ++i) {
        if (!finite_d(p->L[i]) || !(p->L[i] > 0.0)) {
            return MARV_SIM_E_L;
        }
    }
    for (i = 0; i < p->n_trailers; ++i) {
        if (!finite_d(p->Lh[i]) || !(p->Lh[i] >= 0.0)) {
            return MARV_SIM_E_LH;
        }
    }
    if (!finite_d(p->b) || !(p->b >= 0.0)) {
        return MARV_SIM_E_B;
    }
    if (!finite_d(p->track) || !(p->track > 0.0)) {
        return MARV_SIM_E_TRACK;
    }
    if (!finite_d(p->wheel_radius) || !(p->wheel_radius > 0.0)) {
        return MARV_SIM_E_WHEEL_RADIUS;
    }
    if (p->u_limit_enabled && (!finite_d(p->u_limit) || !(p->u_limit > 0.0))) {
        return MARV_SIM_E_U_LIMIT;
    }
    if (p->w_limit_enabled && (!finite_d(p->w_limit) || !(p->w_limit > 0.0))) {
        return MARV_SIM_E_W_LIMIT;
    }
    if (!finite_d(p->rk4_dt) || !(p->rk4_dt > 0.0) || p->rk4_dt > 0.1) {
        return MARV_SIM_E_RK4_DT;
    }
    if (!finite_d(p->jackknife_threshold) || !(p->jackknife_threshold > 0.0) ||
        p->jackknife_threshold > MARV_SIM_PI) {
        return MARV_SIM_E_JACKKNIFE;
    }
    return MARV_SIM_OK;
}

static int state_finite(const marv_sim_plant_state *s, int n)
{
    int i;
    if (!finite_d(s->x0) || !finite_d(s->y0) || !finite_d(s->psi0) || !finite_d(s->u0) ||
        !finite_d(s->w0) || !finite_d(s->wheel_travel[0]) || !finite_d(s->wheel_travel[1])) {
        return 0;
    }
    for (i = 1; i <= n; ++i) {
        if (!finite_d(s->gamma[i])) {
            return 0;
        }
    }
    return 1;
}

/* Which hitch (1..N) is at or beyond the threshold, 0 if none. */
static int jackknife_hitch(const marv_sim_plant *pl)
{
    int i;
    for (i = 1; i <= pl->p.n_trailers; ++i) {
        if (fabs(pl->s.gamma[i]) >= pl->p.jackknife_threshold) {
            return i;
        }
    }
    return 0;
}

static void latch_reset(marv_sim_plant *pl)
{
    int h = jackknife_hitch(pl);
    pl->jackknifed = h != 0 ? 1 : 0;
    pl->jackknife_hitch = h;
    pl->jackknife_time = h != 0 ? pl->t : 0.0;
}

int marv_sim_plant_init(marv_sim_plant *pl, const marv_sim_plant_params *p)
{
    int rc;
    if (pl == NULL || p == NULL) {
        return MARV_SIM_E_NULL;
    }
    memset(pl, 0, sizeof(*pl));
    rc = marv_sim_plant_params_validate(p);
    if (rc != MARV_SIM_OK) {
        return rc;
    }
    pl->p = *p;
    pl->initialised = 1;
    latch_reset(pl);
    return MARV_SIM_OK;
}

int marv_sim_plant_set_state(marv_sim_plant *pl, const marv_sim_plant_state *s, double t)
{
    int i;
    if (pl == NULL || s == NULL) {
        return MARV_SIM_E_NULL;
    }
    if (!pl->initialised) {
        return MARV_SIM_E_NOT_INIT;
    }
    if (!state_finite(s, pl->p.n_trailers) || !finite_d(t)) {
        return MARV_SIM_E_NONFINITE;
    }
    pl->s = *s;
    pl->s.gamma[0] = 0.0;
    for (i = pl->p.n_trailers + 1; i < MARV_SIM_MAX_ELEMENTS; ++i) {
        pl->s.gamma[i] = 0.0;
    }
    pl->t = t;
    pl->u_cmd = 0.0;
    pl->w_cmd = 0.0;
    latch_reset(pl);
    return MARV_SIM_OK;
}

int marv_sim_plant_set_from_control_point(marv_sim_plant *pl, double xc, double yc,
                                          double psi_n, const double *gamma)
{
    marv_sim_plant_state s;
    double x, y, psi;
    int i, n;
    if (pl == NULL) {
        return MARV_SIM_E_NULL;
    }
    if (!pl->initialised) {
        return MARV_SIM_E_NOT_INIT;
    }
    n = pl->p.n_trailers;
    if (!finite_d(xc) || !finite_d(yc) || !finite_d(psi_n)) {
        return MARV_SIM_E_NONFINITE;
    }
    memset(&s, 0, sizeof(s));
    for (i = 1; i <= n; ++i) {
        s.gamma[i] = gamma != NULL ? gamma[i] : 0.0;
        if (!finite_d(s.gamma[i])) {
            return MARV_SIM_E_NONFINITE;
        }
    }
    /* Last axle from the control point, then walk towards the tractor. */
    psi = psi_n;
    x = xc + pl->p.b * cos(psi);
    y = yc + pl->p.b * sin(psi);
    for (i = n; i >= 1; --i) {
        double psi_prev = psi + s.gamma[i];
        x = x + pl->p.L[i] * cos(psi) + pl->p.Lh[i - 1] * cos(psi_prev);
        y = y + pl->p.L[i] * sin(psi) + pl->p.Lh[i - 1] * sin(psi_prev);
        psi = psi_prev;
    }
    s.x0 = x;
    s.y0 = y;
    s.psi0 = psi;
    return marv_sim_plant_set_state(pl, &s, 0.0);
}

void marv_sim_plant_saturate(const marv_sim_plant_params *p, double u_ref, double w_ref,
                             double *u_out, double *w_out)
{
    double u = u_ref, w = w_ref;
    if (p != NULL && p->u_limit_enabled) {
        if (u > p->u_limit) {
            u = p->u_limit;
        } else if (u < -p->u_limit) {
            u = -p->u_limit;
        }
    }
    if (p != NULL && p->w_limit_enabled) {
        if (w > p->w_limit) {
            w = p->w_limit;
        } else if (w < -p->w_limit) {
            w = -p->w_limit;
        }
    }
    if (u_out != NULL) {
        *u_out = u;
    }
    if (w_out != NULL) {
        *w_out = w;
    }
}

void marv_sim_plant_derivative(const marv_sim_plant_params *p, const marv_sim_plant_state *s,
                               double u_ref, double w_ref, marv_sim_plant_state *ds)
{
    const double *th = p->theta;
    double u_prev = s->u0, w_prev = s->w0;
    int i;
    memset(ds, 0, sizeof(*ds));
    ds->u0 = th[2] / th[0] * s->w0 * s->w0 - th[3] / th[0] * s->u0 + u_ref / th[0];
    ds->w0 = -th[4] / th[1] * s->u0 * s->w0 - th[5] / th[1] * s->w0 + w_ref / th[1];
    ds->x0 = s->u0 * cos(s->psi0);
    ds->y0 = s->u0 * sin(s->psi0);
    ds->psi0 = s->w0;
    for (i = 1; i <= p->n_trailers; ++i) {
        double g = s->gamma[i];
        double sg = sin(g), cg = cos(g);
        double lh = p->Lh[i - 1];
        double w_i = (u_prev * sg - w_prev * lh * cg) / p->L[i];
        double u_i = u_prev * cg + w_prev * lh * sg;
        ds->gamma[i] = w_prev - w_i;
        u_prev = u_i;
        w_prev = w_i;
    }
    ds->wheel_travel[0] = s->u0 - s->w0 * p->track * 0.5;
    ds->wheel_travel[1] = s->u0 + s->w0 * p->track * 0.5;
}

/* out = a + h * d */
static void axpy(const marv_sim_plant_state *a, double h, const marv_sim_plant_state *d,
                 marv_sim_plant_state *out, int n)
{
    int i;
    out->x0 = a->x0 + h * d->x0;
    out->y0 = a->y0 + h * d->y0;
    out->psi0 = a->psi0 + h * d->psi0;
    out->u0 = a->u0 + h * d->u0;
    out->w0 = a->w0 + h * d->w0;
    out->gamma[0] = 0.0;
    for (i = 1; i <= n; ++i) {
        out->gamma[i] = a->gamma[i] + h * d->gamma[i];
    }
    for (i = n + 1; i < MARV_SIM_MAX_ELEMENTS; ++i) {
        out->gamma[i] = 0.0;
    }
    out->wheel_travel[0] = a->wheel_travel[0] + h * d->wheel_travel[0];
    out->wheel_travel[1] = a->wheel_travel[1] + h * d->wheel_travel[1];
}

static void rk4_step(const marv_sim_plant_params *p, marv_sim_plant_state *s, double u_ref,
                     double w_ref, double h)
{
    marv_sim_plant_state k1, k2, k3, k4, tmp, sum;
    int n = p->n_trailers;
    int i;
    marv_sim_plant_derivative(p, s, u_ref, w_ref, &k1);
    axpy(s, 0.5 * h, &k1, &tmp, n);
    marv_sim_plant_derivative(p, &tmp, u_ref, w_ref, &k2);
    axpy(s, 0.5 * h, &k2, &tmp, n);
    marv_sim_plant_derivative(p, &tmp, u_ref, w_ref, &k3);
    axpy(s, h, &k3, &tmp, n);
    marv_sim_plant_derivative(p, &tmp, u_ref, w_ref, &k4);
    /* sum = k1 + 2 k2 + 2 k3 + k4 */
    sum.x0 = k1.x0 + 2.0 * k2.x0 + 2.0 * k3.x0 + k4.x0;
    sum.y0 = k1.y0 + 2.0 * k2.y0 + 2.0 * k3.y0 + k4.y0;
    sum.psi0 = k1.psi0 + 2.0 * k2.psi0 + 2.0 * k3.psi0 + k4.psi0;
    sum.u0 = k1.u0 + 2.0 * k2.u0 + 2.0 * k3.u0 + k4.u0;
    sum.w0 = k1.w0 + 2.0 * k2.w0 + 2.0 * k3.w0 + k4.w0;
    for (i = 0; i < MARV_SIM_MAX_ELEMENTS; ++i) {
        sum.gamma[i] = k1.gamma[i] + 2.0 * k2.gamma[i] + 2.0 * k3.gamma[i] + k4.gamma[i];
    }
    for (i = 0; i < 2; ++i) {
        sum.wheel_travel[i] = k1.wheel_travel[i] + 2.0 * k2.wheel_travel[i] +
                              2.0 * k3.wheel_travel[i] + k4.wheel_travel[i];
    }
    axpy(s, h / 6.0, &sum, &tmp, n);
    *s = tmp;
}

int marv_sim_plant_step(marv_sim_plant *pl, double u_ref, double w_ref, double dt)
{
    double nsub_d, h, t0;
    long nsub, k;
    double u, w;
    if (pl == NULL) {
        return MARV_SIM_E_NULL;
    }
    if (!pl->initialised) {
        return MARV_SIM_E_NOT_INIT;
    }
    if (!finite_d(u_ref) || !finite_d(w_ref)) {
        return MARV_SIM_E_NONFINITE;
    }
    if (!finite_d(dt) || !(dt > 0.0)) {
        return MARV_SIM_E_DT;
    }
    /* Tolerance so that e.g. 0.1 / 0.001 gives 100 sub-steps, not 101. */
    nsub_d = ceil(dt / pl->p.rk4_dt - 1e-9);
    if (nsub_d < 1.0) {
        nsub_d = 1.0;
    }
    if (nsub_d > MAX_SUBSTEPS) {
        return MARV_SIM_E_DT;
    }
    nsub = (long)nsub_d;
    h = dt / nsub_d;
    marv_sim_plant_saturate(&pl->p, u_ref, w_ref, &u, &w);
    pl->u_cmd = u;
    pl->w_cmd = w;
    t0 = pl->t;
    for (k = 1; k <= nsub; ++k) {
        rk4_step(&pl->p, &pl->s, u, w, h);
        pl->t = t0 + (double)k * h;
        if (!pl->jackknifed) {
            int hitch = jackknife_hitch(pl);
            if (hitch != 0) {
                pl->jackknifed = 1;
                pl->jackknife_hitch = hitch;
                pl->jackknife_time = pl->t;
            }
        }
    }
    pl->t = t0 + dt;
    if (!state_finite(&pl->s, pl->p.n_trailers)) {
        return MARV_SIM_E_DIVERGED;
    }
    return MARV_SIM_OK;
}

int marv_sim_plant_jackknife_now(const marv_sim_plant *pl)
{
    if (pl == NULL || !pl->initialised) {
        return 0;
    }
    return jackknife_hitch(pl) != 0 ? 1 : 0;
}

void marv_sim_plant_get_output(const marv_sim_plant *pl, marv_sim_plant_output *out)
{
    const marv_sim_plant_params *p;
    int i, n;
    if (pl == NULL || out == NULL) {
        return;
    }
    memset(out, 0, sizeof(*out));
    p = &pl->p;
    n = p->n_trailers;
    out->n_trailers = n;
    out->t = pl->t;
    out->x[0] = pl->s.x0;
    out->y[0] = pl->s.y0;
    out->psi[0] = pl->s.psi0;
    out->u[0] = pl->s.u0;
    out->w[0] = pl->s.w0;
    for (i = 1; i <= n; ++i) {
        double g = pl->s.gamma[i];
        double lh = p->Lh[i - 1];
        double psi_prev = out->psi[i - 1];
        out->gamma[i] = g;
        out->psi[i] = psi_prev - g;
        out->hitch_x[i] = out->x[i - 1] - lh * cos(psi_prev);
        out->hitch_y[i] = out->y[i - 1] - lh * sin(psi_prev);
        out->x[i] = out->hitch_x[i] - p->L[i] * cos(out->psi[i]);
        out->y[i] = out->hitch_y[i] - p->L[i] * sin(out->psi[i]);
        out->w[i] = (out->u[i - 1] * sin(g) - out->w[i - 1] * lh * cos(g)) / p->L[i];
        out->u[i] = out->u[i - 1] * cos(g) + out->w[i - 1] * lh * sin(g);
    }
    for (i = 0; i <= n; ++i) {
        out->psi_dot[i] = out->w[i];
    }
    out->xc = out->x[n] - p->b * cos(out->psi[n]);
    out->yc = out->y[n] - p->b * sin(out->psi[n]);
    out->wheel_left = pl->s.u0 - pl->s.w0 * p->track * 0.5;
    out->wheel_right = pl->s.u0 + pl->s.w0 * p->track * 0.5;
    out->jackknife_now = jackknife_hitch(pl) != 0 ? 1 : 0;
}
