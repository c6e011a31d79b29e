/**
 * @file marv_path.c
 * @brief Reference paths and the closest-point tracker (see marv_path.h for the contract).
 */
#include "marv/marv_path.h"

#include <string.h>

#include "marv/marv_math.h"

/* Lemniscate local window half-width limits [rad of t]. The upper bound keeps the reach of
 * the window plus its shifts, (1 + MARV_PATH_MAX_SHIFTS) * pi/8 = pi/2, below the pi that
 * separates the two branches through the crossing. */
#define LEM_H_MIN MARV_R(0.049087385212340519) /* pi/64 (the float quotient MARV_PI / 64) */
#define LEM_H_MAX MARV_R(0.39269908169872415)  /* pi/8 (the float quotient MARV_PI / 8) */
/* Simpson sub-interval of the lemniscate arc length [rad of t]: pi/64. */
#define LEM_ARC_STEP MARV_R(0.049087385212340519)
/* Trapezoid points of the lemniscate lap length (spectrally accurate for periodic f). */
#define LEM_LAP_POINTS 128u
/* Golden-section iterations of the fallback refinement. */
#define GOLDEN_ITERS 20
#define GOLDEN_R MARV_R(0.61803398874989484820)
/* Newton's convergence tolerance on the step, relative to 1 + |t|: float32's resolution for
 * |t| <= pi; in fixed point 1 LSB (1e-7 is 0 in Q16.16), so that a step of rounding noise
 * ends the loop. */
#if MARV_FIXED
#define NEWTON_TOL MARV_EPS
#else
#define NEWTON_TOL MARV_R(1e-7)
#endif

/* ----------------------------------------------------------------------------------------- */
/* Evaluation                                                                                */
/* ----------------------------------------------------------------------------------------- */

static int type_valid(marv_path_type type)
{
    return (type == MARV_PATH_LEMNISCATE || type == MARV_PATH_CIRCLE || type == MARV_PATH_LINE ||
            type == MARV_PATH_POLYLINE)
               ? 1
               : 0;
}

/* sqrt(x^2 + y^2): a segment's length, a direction's norm, a query's distance. */
static marv_real path_hypot(marv_real x, marv_real y)
{
#if MARV_FIXED
    /* Scaled by the larger magnitude m: in Q16.16 x^2 + y^2 would lose lengths below 4 mm (a
     * square's LSB is 1.5e-5 m^2) and saturate beyond 181 m; m sqrt(1 + r^2) is within
     * 1.5 LSB x m + 0.5 LSB (relative 2.3e-5) over the whole range. */
    const marv_real ax = marv_fabs(x);
    const marv_real ay = marv_fabs(y);
    const marv_real m = marv_max(ax, ay);
    const marv_real r = marv_div(marv_min(ax, ay), m, MARV_R(0.0)); /* in [0, 1]; 0 for m = 0 */
    return marv_mul(m, marv_sqrt(marv_add(MARV_R(1.0), marv_mul(r, r))));
#else
    return marv_sqrt(marv_add(marv_mul(x, x), marv_mul(y, y)));
#endif
}

/* (marv_quot, marv_math.h: a / b for a divisor that is a non-zero constant or bounded away
 * from 0 by construction) */

/* ds/dt of the lemniscate: a / sqrt(1 + sin^2 t). */
static marv_real lem_speed(marv_real a, marv_real t)
{
    const marv_real st = marv_sin(t);
    return marv_div(a, marv_sqrt(marv_add(MARV_R(1.0), marv_mul(st, st))), a);
}

/* The lemniscate's point and, with `what` >= LEM_TANGENT / LEM_ALL, its tangent and ds/dt,
 * kappa. The searches ask only for what they use: the squared distance needs the point alone,
 * the projection the point and the tangent. Every quantity is computed by the same operations
 * whatever `what` is, so a partial evaluation equals the full one bit for bit. */
#define LEM_POINT 0
#define LEM_TANGENT 1
#define LEM_ALL 2
static void lem_eval_part(marv_real a, marv_real t, int what, marv_path_point *o)
{
    marv_real st;
    marv_real ct;
    marv_real s2;
    marv_real d;
    marv_real sq;
    marv_real d32;
    marv_sincos(t, &st, &ct);
    s2 = marv_mul(st, st);
    d = marv_add(MARV_R(1.0), s2);  /* >= 1 */
    o->x = marv_div(marv_mul(a, ct), d, MARV_R(0.0));
    o->y = marv_div(marv_mul(marv_mul(a, st), ct), d, MARV_R(0.0));
    if (what == LEM_POINT) {
        return;
    }
    sq = marv_sqrt(d);     /* >= 1 */
    d32 = marv_mul(d, sq);          /* >= 1 */
    o->tx = marv_div(marv_mul(marv_neg(st), marv_sub(MARV_R(3.0), s2)), d32, MARV_R(0.0));
    o->ty = marv_div(marv_sub(MARV_R(1.0), marv_mul(MARV_R(3.0), s2)), d32, MARV_R(1.0));
    if (what == LEM_TANGENT) {
        return;
    }
    o->ds_dt = marv_div(a, sq, a);
    o->kappa = marv_div(marv_mul(MARV_R(3.0), ct), marv_mul(a, sq), MARV_R(0.0));
}

static void lem_eval(marv_real a, marv_real t, marv_path_point *o)
{
    lem_eval_part(a, t, LEM_ALL, o);
}

static void circle_eval(marv_real r, marv_real t, marv_path_point *o)
{
    marv_real st;
    marv_real ct;
    marv_sincos(t, &st, &ct);
    o->x = marv_mul(r, ct);
    o->y = marv_mul(r, st);
    o->tx = marv_neg(st);
    o->ty = ct;
    o->ds_dt = r;
    o->kappa = marv_div(MARV_R(1.0), r, MARV_R(0.0));
}

/* Unit direction of polyline segment k (length >= MARV_PATH_MIN_SEGMENT by validation). */
static void poly_dir(const marv_path *p, uint32_t k, marv_real *ux, marv_real *uy,
                     marv_real *len)
{
    const marv_real ex = marv_sub(p->px[k + 1u], p->px[k]);
    const marv_real ey = marv_sub(p->py[k + 1u], p->py[k]);
    const marv_real l = path_hypot(ex, ey);
    *ux = marv_div(ex, l, MARV_R(1.0));
    *uy = marv_div(ey, l, MARV_R(0.0));
    *len = l;
}

static void poly_eval(const marv_path *p, marv_real s, marv_path_point *o)
{
    marv_real sc = s;
    uint32_t k = 0u;
    marv_real ux;
    marv_real uy;
    marv_real len;
    marv_real tau;
    sc = marv_clamp(sc, MARV_R(0.0), p->length);
    while (k + 2u < p->n && marv_le(p->s[k + 1u], sc)) {
        ++k;
    }
    poly_dir(p, k, &ux, &uy, &len);
    tau = marv_clamp(marv_sub(sc, p->s[k]), MARV_R(0.0), len);
    o->x = marv_add(p->px[k], marv_mul(tau, ux));
    o->y = marv_add(p->py[k], marv_mul(tau, uy));
    o->tx = ux;
    o->ty = uy;
    o->ds_dt = MARV_R(1.0);
    o->kappa = MARV_R(0.0);
}

/* Evaluation without argument checks (path type valid, t finite), without the heading: the
 * closest-point searches only use the position and the tangent (atan2 would be ~17 % of a
 * control step on the Cortex-M4F). o->heading is left unset. */
static void eval_geom(const marv_path *p, marv_real t, marv_path_point *o)
{
    switch (p->type) {
    case MARV_PATH_LEMNISCATE:
        lem_eval(p->a, t, o);
        break;
    case MARV_PATH_CIRCLE:
        circle_eval(p->r, t, o);
        break;
    case MARV_PATH_LINE:
        o->x = marv_add(p->x0, marv_mul(t, p->dx));
        o->y = marv_add(p->y0, marv_mul(t, p->dy));
        o->tx = p->dx;
        o->ty = p->dy;
        o->ds_dt = MARV_R(1.0);
        o->kappa = MARV_R(0.0);
        break;
    case MARV_PATH_POLYLINE:
    default:
        poly_eval(p, t, o);
        break;
    }
}

/* Full evaluation without argument checks (path type valid, t finite). */
static void eval_raw(const marv_path *p, marv_real t, marv_path_point *o)
{
    eval_geom(p, t, o);
    o->heading = marv_atan2(o->ty, o->tx);
}

int marv_path_eval(const marv_path *path, marv_real t, marv_path_point *out)
{
    if (path == NULL || out == NULL) {
        return MARV_E_NULL;
    }
    if (!type_valid(path->type)) {
        return MARV_PATH_E_TYPE;
    }
    if (!marv_isfinite(t)) {
        return MARV_PATH_E_NONFINITE;
    }
    eval_raw(path, t, out);
    return MARV_OK;
}

marv_real marv_path_length(const marv_path *path)
{
    if (path == NULL || !type_valid(path->type)) {
        return MARV_R(0.0);
    }
    /* cppcheck-suppress nullPointerRedundantCheck ; path == NULL returned above (cppcheck misreads the guard's || chain in the fixed-point configuration, where type_valid's checks fold) */
    return path->length;
}

int marv_path_is_closed(const marv_path *path)
{
    if (path == NULL) {
        return 0;
    }
    return (path->type == MARV_PATH_LEMNISCATE || path->type == MARV_PATH_CIRCLE) ? 1 : 0;
}

/* ----------------------------------------------------------------------------------------- */
/* Initialisation                                                                            */
/* ----------------------------------------------------------------------------------------- */

static void path_clear(marv_path *p)
{
    (void)memset(p, 0, sizeof(*p));
    p->type = MARV_PATH_NONE;
}

/* A size or coordinate the path code can hold (MARV_PATH_MAX_EXTENT). */
static int beyond_extent(marv_real v)
{
    return marv_gt(marv_fabs(v), MARV_PATH_MAX_EXTENT) ? 1 : 0;
}

int marv_path_init_lemniscate(marv_path *path, marv_real a)
{
    uint32_t k;
    marv_real sum = MARV_R(0.0);
    const marv_real step = marv_quot(MARV_TWO_PI, marv_from_int((int32_t)LEM_LAP_POINTS));
    if (path == NULL) {
        return MARV_E_NULL;
    }
    path_clear(path);
    if (!marv_isfinite(a)) {
        return MARV_PATH_E_NONFINITE;
    }
    if (!marv_gt(a, MARV_R(0.0))) {
        return MARV_PATH_E_A;
    }
    if (beyond_extent(a) != 0) {
        return MARV_PATH_E_EXTENT;
    }
    /* Lap length: trapezoid rule on the periodic integrand (exponentially convergent). */
    for (k = 0u; k < LEM_LAP_POINTS; ++k) {
        sum = marv_add(sum, lem_speed(a, marv_mul(marv_from_int((int32_t)k), step)));
    }
    path->a = a;
    path->length = marv_mul(sum, step);
    path->type = MARV_PATH_LEMNISCATE;
    return MARV_OK;
}

int marv_path_init_circle(marv_path *path, marv_real r)
{
    if (path == NULL) {
        return MARV_E_NULL;
    }
    path_clear(path);
    if (!marv_isfinite(r)) {
        return MARV_PATH_E_NONFINITE;
    }
    if (!marv_gt(r, MARV_R(0.0))) {
        return MARV_PATH_E_R;
    }
    if (beyond_extent(r) != 0) {
        return MARV_PATH_E_EXTENT;
    }
    path->r = r;
    path->length = marv_mul(MARV_TWO_PI, r);
    path->type = MARV_PATH_CIRCLE;
    return MARV_OK;
}

int marv_path_init_line(marv_path *path, marv_real x0, marv_real y0, marv_real dx, marv_real dy)
{
    marv_real norm;
    if (path == NULL) {
        return MARV_E_NULL;
    }
    path_clear(path);
    if (!marv_isfinite(x0) || !marv_isfinite(y0) || !marv_isfinite(dx) || !marv_isfinite(dy)) {
        return MARV_PATH_E_NONFINITE;
    }
    if (beyond_extent(x0) || beyond_extent(y0)) {
        return MARV_PATH_E_EXTENT;
    }
    norm = path_hypot(dx, dy);
    if (!marv_ge(norm, MARV_EPS)) {
        return MARV_PATH_E_ZERO_DIRECTION;
    }
    path->x0 = x0;
    path->y0 = y0;
    path->dx = marv_div(dx, norm, MARV_R(1.0));
    path->dy = marv_div(dy, norm, MARV_R(0.0));
    path->length = MARV_R(0.0);
    path->type = MARV_PATH_LINE;
    return MARV_OK;
}

int marv_path_init_line_heading(marv_path *path, marv_real x0, marv_real y0, marv_real heading)
{
    if (path == NULL) {
        return MARV_E_NULL;
    }
    if (!marv_isfinite(heading)) {
        path_clear(path);
        return MARV_PATH_E_NONFINITE;
    }
    {
        marv_real sh;
        marv_real ch;
        marv_sincos(heading, &sh, &ch);
        return marv_path_init_line(path, x0, y0, ch, sh);
    }
}

int marv_path_init_polyline(marv_path *path, const marv_real *x, const marv_real *y, size_t n)
{
    size_t k;
    marv_real s = MARV_R(0.0);
    if (path == NULL || x == NULL || y == NULL) {
        if (path != NULL) {
            path_clear(path);
        }
        return MARV_E_NULL;
    }
    path_clear(path);
    if (n < 2u) {
        return MARV_PATH_E_FEW_POINTS;
    }
    if (n > (size_t)MARV_PATH_MAX_POINTS) {
        return MARV_PATH_E_MANY_POINTS;
    }
    for (k = 0u; k < n; ++k) {
        if (!marv_isfinite(x[k]) || !marv_isfinite(y[k])) {
            return MARV_PATH_E_NONFINITE;
        }
        if (beyond_extent(x[k]) || beyond_extent(y[k])) {
            return MARV_PATH_E_EXTENT;
        }
    }
    for (k = 0u; k + 1u < n; ++k) {
        const marv_real ex = marv_sub(x[k + 1u], x[k]);
        const marv_real ey = marv_sub(y[k + 1u], y[k]);
        const marv_real l = path_hypot(ex, ey);
        if (!marv_isfinite(l)) {
            return MARV_PATH_E_NONFINITE;
        }
        if (!marv_ge(l, MARV_PATH_MIN_SEGMENT)) {
            return MARV_PATH_E_ZERO_SEGMENT;
        }
    }
    for (k = 0u; k < n; ++k) {
        path->px[k] = x[k];
        path->py[k] = y[k];
        if (k > 0u) {
            const marv_real ex = marv_sub(x[k], x[k - 1u]);
            const marv_real ey = marv_sub(y[k], y[k - 1u]);
            s = marv_add(s, path_hypot(ex, ey));
        }
        path->s[k] = s;
    }
    path->n = (uint32_t)n;
    path->length = s;
    path->type = MARV_PATH_POLYLINE;
    return MARV_OK;
}

/* ----------------------------------------------------------------------------------------- */
/* Closest point                                                                             */
/* ----------------------------------------------------------------------------------------- */

static marv_real dist2_at(const marv_path *p, marv_real t, marv_real qx, marv_real qy)
{
    marv_path_point e;
    marv_real ex;
    marv_real ey;
    if (p->type == MARV_PATH_LEMNISCATE) {
        lem_eval_part(p->a, t, LEM_POINT, &e);
    } else {
        eval_geom(p, t, &e);
    }
    ex = marv_sub(qx, e.x);
    ey = marv_sub(qy, e.y);
    return marv_add(marv_mul(ex, ex), marv_mul(ey, ey));
}

/* f(t) = (P(t) - q) . T(t): zero at a foot point, - before and + after a local minimum. */
static marv_real proj_at(const marv_path *p, marv_real t, marv_real qx, marv_real qy)
{
    marv_path_point e;
    if (p->type == MARV_PATH_LEMNISCATE) {
        lem_eval_part(p->a, t, LEM_TANGENT, &e);
    } else {
        eval_geom(p, t, &e);
    }
    return marv_add(marv_mul(marv_sub(e.x, qx), e.tx), marv_mul(marv_sub(e.y, qy), e.ty));
}

/* Golden-section minimisation of the squared distance on [lo, hi]. */
static marv_real golden(const marv_path *p, marv_real lo, marv_real hi, marv_real qx,
                        marv_real qy)
{
    marv_real hi_v = hi;
    marv_real lo_v = lo;
    int i;
    marv_real c = marv_sub(hi_v, marv_mul(GOLDEN_R, marv_sub(hi_v, lo_v)));
    marv_real d = marv_add(lo_v, marv_mul(GOLDEN_R, marv_sub(hi_v, lo_v)));
    marv_real fc = dist2_at(p, c, qx, qy);
    marv_real fd = dist2_at(p, d, qx, qy);
    for (i = 0; i < GOLDEN_ITERS; ++i) {
        if (marv_lt(fc, fd)) {
            hi_v = d;
            d = c;
            fd = fc;
            c = marv_sub(hi_v, marv_mul(GOLDEN_R, marv_sub(hi_v, lo_v)));
            fc = dist2_at(p, c, qx, qy);
        } else {
            lo_v = c;
            c = d;
            fc = fd;
            d = marv_add(lo_v, marv_mul(GOLDEN_R, marv_sub(hi_v, lo_v)));
            fd = dist2_at(p, d, qx, qy);
        }
    }
    return marv_lt(fc, fd) ? c : d;
}

/* Safeguarded Newton on f(t) = (P - q) . T inside [lo, hi] with f(lo) <= 0 <= f(hi).
 * f'(t) = ds/dt (1 - kappa e), e = cross-track error; bisection when f' <= 0 or the Newton
 * step leaves the bracket. Converges to a sign change - -> +, i.e. a local minimum. */
static marv_real newton(const marv_path *p, marv_real lo, marv_real hi, marv_real t,
                        marv_real qx, marv_real qy)
{
    marv_real t_v = t;
    marv_real hi_v = hi;
    marv_real lo_v = lo;
    int i;
    /* cppcheck-suppress misra-c2012-15.4 ; two early exits, both with t_v final: an exact root (f == 0) and convergence; a flag in the loop condition would add a test to every Newton iteration */
    for (i = 0; i < MARV_PATH_NEWTON_ITERS; ++i) {
        marv_path_point e;
        marv_real f;
        marv_real fp;
        marv_real cte;
        marv_real tn;
        const marv_real mid = marv_mul(MARV_R(0.5), marv_add(lo_v, hi_v));
        eval_geom(p, t_v, &e);
        f = marv_add(marv_mul(marv_sub(e.x, qx), e.tx), marv_mul(marv_sub(e.y, qy), e.ty));
        if (marv_eq(f, MARV_R(0.0))) {
            break;
        }
        if (marv_lt(f, MARV_R(0.0))) {
            lo_v = t_v;
        } else {
            hi_v = t_v;
        }
        cte = marv_sub(marv_mul(marv_sub(qy, e.y), e.tx), marv_mul(marv_sub(qx, e.x), e.ty));
        fp = marv_mul(e.ds_dt, marv_sub(MARV_R(1.0), marv_mul(e.kappa, cte)));
        tn = marv_gt(fp, MARV_EPS) ? marv_sub(t_v, marv_div(f, fp, MARV_R(0.0))) : mid;
        /* Converged first: once the Newton step is below float resolution it rounds back to
         * t itself (== lo or hi), which the bracket test below would turn into a needless
         * bisection of the whole bracket. */
        if (marv_le(marv_fabs(marv_sub(tn, t_v)),
                    marv_mul(NEWTON_TOL, marv_add(MARV_R(1.0), marv_fabs(t_v))))) {
            if (marv_ge(tn, lo_v) && marv_le(tn, hi_v)) {
                t_v = tn;
            }
            break;
        }
        if (!(marv_gt(tn, lo_v) && marv_lt(tn, hi_v))) {
            tn = marv_mul(MARV_R(0.5), marv_add(lo_v, hi_v));
        }
        t_v = tn;
    }
    return t_v;
}

/* Refine the best sample t_best (squared distance d2_best) inside [lo, hi]. Never worse than
 * the sample. */
static marv_real refine(const marv_path *p, marv_real lo, marv_real hi, marv_real t_best,
                        marv_real d2_best, marv_real qx, marv_real qy)
{
    marv_real t;
    marv_real d2_lim;
    const marv_real flo = proj_at(p, lo, qx, qy);
    const marv_real fhi = proj_at(p, hi, qx, qy);
    if (marv_le(flo, MARV_R(0.0)) && marv_ge(fhi, MARV_R(0.0))) {
        t = newton(p, lo, hi, t_best, qx, qy);
    } else {
        t = golden(p, lo, hi, qx, qy);
    }
#if MARV_FIXED
    /* Q16.16 squared distances carry +-1 LSB of rounding plus 2 d x the points' error: without
     * a slack (1/1024 of d2 + 2 LSB) a lost toss of the last bits returns the sample, up to
     * sqrt(2 LSB) / (ds/dt) in t from the minimum (5e-3 rad on a 0.5 m lemniscate) */
    d2_lim = marv_add(marv_add(d2_best, marv_mul(d2_best, MARV_R(0.0009765625))),
                      MARV_R(3.0517578125e-5));
#else
    d2_lim = d2_best;
#endif
    return marv_le(dist2_at(p, t, qx, qy), d2_lim) ? t : t_best;
}

/* Lemniscate local window [c - h, c + h]. Returns -1 / +1 when the minimum is on the lower /
 * upper boundary with the distance still decreasing outwards (*t_out = that boundary), else 0
 * with the refined minimum in *t_out. */
static int lem_window(const marv_path *p, marv_real c, marv_real h, marv_real qx, marv_real qy,
                      marv_real *t_out)
{
    int j;
    int best = 0;
    marv_real d2_best = MARV_R(0.0);
    const int n = MARV_PATH_LOCAL_SAMPLES;
    const int n_gaps = n - 1;
    const marv_real step = marv_quot(marv_mul(MARV_R(2.0), h), marv_from_int((int32_t)n_gaps));
    const marv_real t0 = marv_sub(c, h);
    marv_real tb;
    for (j = 0; j < n; ++j) {
        const marv_real d2 =
            dist2_at(p, marv_add(t0, marv_mul(marv_from_int((int32_t)j), step)), qx, qy);
        if (j == 0 || marv_lt(d2, d2_best)) {
            d2_best = d2;
            best = j;
        }
    }
    tb = marv_add(t0, marv_mul(marv_from_int((int32_t)best), step));
    if (best == 0 && marv_gt(proj_at(p, tb, qx, qy), MARV_R(0.0))) {
        *t_out = tb;
        return -1;
    }
    if (best == n - 1 && marv_lt(proj_at(p, tb, qx, qy), MARV_R(0.0))) {
        *t_out = tb;
        return 1;
    }
    *t_out = refine(p, (best > 0) ? marv_sub(tb, step) : tb,
                    (best < n - 1) ? marv_add(tb, step) : tb, tb, d2_best, qx, qy);
    return 0;
}

static marv_real lem_global(const marv_path *p, marv_real qx, marv_real qy)
{
    uint32_t k;
    uint32_t best = 0u;
    marv_real d2_best = MARV_R(0.0);
    const marv_real step =
        marv_quot(MARV_TWO_PI, marv_from_int((int32_t)MARV_PATH_GLOBAL_SAMPLES));
    marv_real tb;
    for (k = 0u; k < (uint32_t)MARV_PATH_GLOBAL_SAMPLES; ++k) {
        const marv_real tk = marv_add(marv_neg(MARV_PI), marv_mul(marv_from_int((int32_t)k), step));
        const marv_real d2 = dist2_at(p, tk, qx, qy);
        if (k == 0u || marv_lt(d2, d2_best)) {
            d2_best = d2;
            best = k;
        }
    }
    tb = marv_add(marv_neg(MARV_PI), marv_mul(marv_from_int((int32_t)best), step));
    return marv_wrap_angle(refine(p, marv_sub(tb, step), marv_add(tb, step), tb, d2_best, qx, qy));
}

static marv_real lem_half_window(const marv_path *p, const marv_path_tracker_config *cfg,
                                 marv_real c)
{
    const marv_real h = marv_div(cfg->window_s, lem_speed(p->a, c), LEM_H_MAX);
    return marv_clamp(h, LEM_H_MIN, LEM_H_MAX);
}

/* Polyline: exact closest point on the part of the path inside [lo, hi] (arc length). Returns
 * -1 / +1 when the minimum was clipped by the lower / upper window bound (the distance keeps
 * decreasing beyond it), else 0. */
static int poly_search(const marv_path *p, marv_real lo, marv_real hi, marv_real qx,
                       marv_real qy, marv_real *s_out)
{
    uint32_t k;
    int have = 0;
    int edge = 0;
    marv_real d2_best = MARV_R(0.0);
    marv_real s_best = lo;
    for (k = 0u; k + 1u < p->n; ++k) {
        const marv_real s0 = p->s[k];
        marv_real ux;
        marv_real uy;
        marv_real len;
        marv_real a;
        marv_real b;
        marv_real raw;
        marv_real tau;
        marv_real ex;
        marv_real ey;
        marv_real d2;
        int clip = 0;
        if (marv_lt(p->s[k + 1u], lo) || marv_gt(s0, hi)) {
            continue;
        }
        poly_dir(p, k, &ux, &uy, &len);
        a = marv_max(MARV_R(0.0), marv_sub(lo, s0));
        b = marv_min(len, marv_sub(hi, s0));
        if (marv_lt(b, a)) {
            continue;
        }
        raw = marv_add(marv_mul(marv_sub(qx, p->px[k]), ux), marv_mul(marv_sub(qy, p->py[k]), uy));
        tau = raw;
        if (marv_lt(raw, a)) {
            tau = a;
            /* cppcheck-suppress misra-c2012-10.6 ; the operands are the int constants -1 and 0 (cppcheck types them signed char); the int clip gets exactly -1 or 0 */
            clip = marv_gt(a, MARV_R(0.0)) ? -1 : 0;
        } else if (marv_gt(raw, b)) {
            tau = b;
            /* cppcheck-suppress misra-c2012-10.6 ; the operands are the int constants 1 and 0 (cppcheck types them signed char); the int clip gets exactly 1 or 0 */
            clip = marv_lt(b, len) ? 1 : 0;
        } else {
            /* the projection lies on the segment: tau = raw, no clip */
        }
        ex = marv_sub(qx, marv_add(p->px[k], marv_mul(tau, ux)));
        ey = marv_sub(qy, marv_add(p->py[k], marv_mul(tau, uy)));
        d2 = marv_add(marv_mul(ex, ex), marv_mul(ey, ey));
        if (!have || marv_lt(d2, d2_best)) {
            have = 1;
            d2_best = d2;
            s_best = marv_add(s0, tau);
            edge = clip;
        }
    }
    *s_out = marv_clamp(s_best, MARV_R(0.0), p->length);
    return edge;
}

static marv_real circle_closest(const marv_path *p, marv_real t_prev, marv_real qx,
                                marv_real qy)
{
    bool centre;
    (void)p;
#if MARV_FIXED
    /* |q| < MARV_EPS (1 LSB) is q = 0 in Q16.16; the squared test would never hold there
     * (MARV_EPS^2 rounds to 0) */
    centre = marv_eq(qx, MARV_R(0.0)) && marv_eq(qy, MARV_R(0.0));
#else
    centre = marv_lt(marv_add(marv_mul(qx, qx), marv_mul(qy, qy)), marv_mul(MARV_EPS, MARV_EPS));
#endif
    if (centre) {
        return t_prev; /* every point of the circle is equidistant from the centre */
    }
    return marv_atan2(qy, qx);
}

/* Global search (any type). */
static marv_real global_search(const marv_path *p, marv_real t_prev, marv_real qx, marv_real qy)
{
    marv_real s;
    switch (p->type) {
    case MARV_PATH_LEMNISCATE:
        return lem_global(p, qx, qy);
    case MARV_PATH_CIRCLE:
        return circle_closest(p, t_prev, qx, qy);
    case MARV_PATH_LINE:
        return marv_add(marv_mul(marv_sub(qx, p->x0), p->dx),
                        marv_mul(marv_sub(qy, p->y0), p->dy));
    case MARV_PATH_POLYLINE:
    default:
        (void)poly_search(p, MARV_R(0.0), p->length, qx, qy, &s);
        return s;
    }
}

/* Local search with window shifts; returns 0 on success, 1 when the path is lost. */
static int local_search(const marv_path *p, const marv_path_tracker_config *cfg,
                        marv_real t_prev, marv_real qx, marv_real qy, marv_real *t_out)
{
    int pass;
    int edge = 0;
    marv_real c = t_prev;
    marv_real t = t_prev;
    switch (p->type) {
    case MARV_PATH_CIRCLE:
        *t_out = circle_closest(p, t_prev, qx, qy);
        return 0;
    case MARV_PATH_LINE:
        *t_out = marv_add(marv_mul(marv_sub(qx, p->x0), p->dx),
                          marv_mul(marv_sub(qy, p->y0), p->dy));
        return 0;
    case MARV_PATH_LEMNISCATE:
        for (pass = 0; pass <= MARV_PATH_MAX_SHIFTS; ++pass) {
            edge = lem_window(p, c, lem_half_window(p, cfg, c), qx, qy, &t);
            if (edge == 0) {
                break;
            }
            c = t;
        }
        *t_out = marv_wrap_angle(t);
        return (edge != 0) ? 1 : 0;
    case MARV_PATH_POLYLINE:
    default:
        for (pass = 0; pass <= MARV_PATH_MAX_SHIFTS; ++pass) {
            edge = poly_search(p, marv_sub(c, cfg->window_s), marv_add(c, cfg->window_s), qx, qy,
                               &t);
            if (edge == 0) {
                break;
            }
            c = t;
        }
        *t_out = t;
        return (edge != 0) ? 1 : 0;
    }
}

/* Simpson arc length of the lemniscate from t0 over dt (|dt| <= pi). */
static marv_real lem_arc(marv_real a, marv_real t0, marv_real dt)
{
    uint32_t i;
    const marv_real arcs = marv_quot(marv_fabs(dt), LEM_ARC_STEP); /* in [0, 64] */
    uint32_t m = (uint32_t)marv_trunc_i32(arcs) + 1u; /* pairs of sub-intervals */
    uint32_t n;
    marv_real h;
    marv_real sum;
    if (m > 64u) {
        m = 64u;
    }
    n = 2u * m;
    h = marv_quot(dt, marv_from_int((int32_t)n));
    sum = marv_add(lem_speed(a, t0), lem_speed(a, marv_add(t0, dt)));
    for (i = 1u; i < n; ++i) {
        const marv_real w = ((i & 1u) != 0u) ? MARV_R(4.0) : MARV_R(2.0);
        const marv_real ti = marv_add(t0, marv_mul(marv_from_int((int32_t)i), h));
        sum = marv_add(sum, marv_mul(w, lem_speed(a, ti)));
    }
#if MARV_FIXED
    /* (mean of the weighted speeds) x dt: sum h / 3 would carry the rounding of h = dt / n
     * (0.5 LSB, 1 % of a 100 LSB step: a 0.5 % drift of progress), and sum dt may exceed
     * the range (sum <= 384 a) */
    return marv_mul(marv_div(sum, marv_from_int((int32_t)(3u * n)), MARV_R(0.0)), dt);
#else
    return marv_quot(marv_mul(sum, h), MARV_R(3.0));
#endif
}

/* Signed arc length from t0 to t1 (the short way on closed curves). */
static marv_real arc_between(const marv_path *p, marv_real t0, marv_real t1)
{
    switch (p->type) {
    case MARV_PATH_LEMNISCATE:
        return lem_arc(p->a, t0, marv_wrap_angle(marv_sub(t1, t0)));
    case MARV_PATH_CIRCLE:
        return marv_mul(p->r, marv_wrap_angle(marv_sub(t1, t0)));
    case MARV_PATH_LINE:
    case MARV_PATH_POLYLINE:
    default:
        return marv_sub(t1, t0);
    }
}

static void progress_add(marv_path_tracker *tr, marv_real ds)
{
    /* Kahan-compensated summation. */
    const marv_real y = marv_sub(ds, tr->progress_c);
    const marv_real sum = marv_add(tr->progress, y);
    tr->progress_c = marv_sub(marv_sub(sum, tr->progress), y);
    tr->progress = sum;
}

static void fill_result(const marv_path *p, const marv_path_tracker *tr, marv_real qx,
                        marv_real qy, int relocated, marv_path_result *out)
{
    marv_real ex;
    marv_real ey;
    if (out == NULL) {
        return;
    }
    out->t = tr->t;
    eval_raw(p, tr->t, &out->pt);
    ex = marv_sub(qx, out->pt.x);
    ey = marv_sub(qy, out->pt.y);
    out->distance = path_hypot(ex, ey);
    out->cross_track = marv_sub(marv_mul(ey, out->pt.tx), marv_mul(ex, out->pt.ty));
    out->progress = tr->progress;
    out->relocated = relocated;
    out->end = 0;
    if (p->type == MARV_PATH_POLYLINE) {
        if (marv_le(tr->t, MARV_R(0.0))) {
            out->end = -1;
        } else if (marv_ge(tr->t, p->length)) {
            out->end = 1;
        } else {
            /* inside the polyline: out->end stays 0 */
        }
    }
}

static int cfg_check(const marv_path_tracker_config *cfg)
{
    if (!marv_isfinite(cfg->window_s) || !marv_gt(cfg->window_s, MARV_R(0.0))) {
        return MARV_PATH_E_WINDOW;
    }
    if (!marv_isfinite(cfg->lost_distance) || !marv_gt(cfg->lost_distance, MARV_R(0.0))) {
        return MARV_PATH_E_LOST_DISTANCE;
    }
    return MARV_OK;
}

void marv_path_tracker_default_config(marv_path_tracker_config *cfg)
{
    if (cfg == NULL) {
        return;
    }
    cfg->window_s = MARV_R(0.75);
    cfg->lost_distance = MARV_R(0.5);
    cfg->check_period = 20u;
}

int marv_path_tracker_init(marv_path_tracker *tracker, const marv_path *path,
                           const marv_path_tracker_config *cfg, marv_real qx, marv_real qy,
                           marv_path_result *out)
{
    marv_path_tracker_config c;
    int rc;
    if (tracker == NULL || path == NULL) {
        return MARV_E_NULL;
    }
    if (!type_valid(path->type)) {
        return MARV_PATH_E_TYPE;
    }
    if (!marv_isfinite(qx) || !marv_isfinite(qy)) {
        return MARV_PATH_E_NONFINITE;
    }
    if (cfg != NULL) {
        c = *cfg;
    } else {
        marv_path_tracker_default_config(&c);
    }
    rc = cfg_check(&c);
    if (rc != MARV_OK) {
        return rc;
    }
    (void)memset(tracker, 0, sizeof(*tracker));
    tracker->cfg = c;
    tracker->type = path->type;
    tracker->t = global_search(path, MARV_R(0.0), qx, qy);
    tracker->progress = MARV_R(0.0);
    tracker->progress_c = MARV_R(0.0);
    tracker->calls_since_global = 0u;
    tracker->n_global = 1u;
    fill_result(path, tracker, qx, qy, 1, out);
    return MARV_OK;
}

static int track_check(const marv_path_tracker *tracker, const marv_path *path, marv_real qx,
                       marv_real qy)
{
    if (tracker == NULL || path == NULL) {
        return MARV_E_NULL;
    }
    if (!type_valid(path->type)) {
        return MARV_PATH_E_TYPE;
    }
    if (tracker->type != path->type) {
        return MARV_PATH_E_TRACKER;
    }
    if (!marv_isfinite(qx) || !marv_isfinite(qy)) {
        return MARV_PATH_E_NONFINITE;
    }
    return MARV_OK;
}

static void commit(marv_path_tracker *tr, const marv_path *p, marv_real t)
{
    progress_add(tr, arc_between(p, tr->t, t));
    tr->t = t;
}

static void note_global(marv_path_tracker *tr)
{
    tr->calls_since_global = 0u;
    if (tr->n_global < UINT32_MAX) {
        ++tr->n_global;
    }
}

int marv_path_track(marv_path_tracker *tracker, const marv_path *path, marv_real qx,
                    marv_real qy, marv_path_result *out)
{
    marv_real t;
    int relocated = 0;
    const int rc = track_check(tracker, path, qx, qy);
    if (rc != MARV_OK) {
        return rc;
    }
    if (tracker->calls_since_global < UINT32_MAX) {
        ++tracker->calls_since_global;
    }
    if (local_search(path, &tracker->cfg, tracker->t, qx, qy, &t) != 0) {
        /* (a) lost: the minimum is still on a window boundary after the last shift. */
        t = global_search(path, tracker->t, qx, qy);
        note_global(tracker);
        relocated = 1;
    } else if (tracker->calls_since_global >= tracker->cfg.check_period) {
        /* (b) rare global check while far from the path. */
        const marv_real d2_local = dist2_at(path, t, qx, qy);
        const marv_real lost = tracker->cfg.lost_distance;
        if (marv_gt(d2_local, marv_mul(lost, lost))) {
            const marv_real tg = global_search(path, tracker->t, qx, qy);
            const marv_real ratio2 = marv_mul(MARV_PATH_RELOCATE_RATIO, MARV_PATH_RELOCATE_RATIO);
            note_global(tracker);
            if (marv_lt(dist2_at(path, tg, qx, qy), marv_mul(ratio2, d2_local))) {
                t = tg;
                relocated = 1;
            }
        }
    } else {
        /* found and not due for the periodic global check: the local result stands */
    }
    commit(tracker, path, t);
    fill_result(path, tracker, qx, qy, relocated, out);
    return MARV_OK;
}

int marv_path_tracker_relocate(marv_path_tracker *tracker, const marv_path *path, marv_real qx,
                               marv_real qy, marv_path_result *out)
{
    marv_real t;
    const int rc = track_check(tracker, path, qx, qy);
    if (rc != MARV_OK) {
        return rc;
    }
    t = global_search(path, tracker->t, qx, qy);
    note_global(tracker);
    commit(tracker, path, t);
    fill_result(path, tracker, qx, qy, 1, out);
    return MARV_OK;
}
