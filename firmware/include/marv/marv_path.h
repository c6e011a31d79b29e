/**
 * @file marv_path.h
 * @brief Reference paths (lemniscate, circle, line, polyline) and a closest-point tracker.
 *
 * One path interface, no heap, no function pointers: `marv_path` is a tagged struct (type enum
 * plus the parameters of every type) filled by one of the `marv_path_init_*()` functions.
 *
 * Path types and their parameter `t` (all lengths in metres, angles in radians):
 *  - LEMNISCATE (Bernoulli, half-width a, centred at the origin):
 *        x = a cos t / (1 + sin^2 t),   y = a sin t cos t / (1 + sin^2 t),
 *    t in (-pi, pi], period 2 pi. t = 0 is the right vertex (a, 0), where the path runs towards
 *    +y (the right lobe is run counter-clockwise, the left lobe clockwise). The two branches
 *    cross at the origin at t = +pi/2 (heading -135 deg) and t = -pi/2 (heading -45 deg).
 *    ds/dt = a / sqrt(1 + sin^2 t); signed curvature = 3 cos t / (a sqrt(1 + sin^2 t))
 *    (|kappa| = 3 rho / a^2 with rho the distance from the origin). Total length ~ 5.2441 a.
 *  - CIRCLE (radius r, centred at the origin, counter-clockwise): x = r cos t, y = r sin t,
 *    t in (-pi, pi], period 2 pi, ds/dt = r, curvature = +1/r.
 *  - LINE (infinite straight line through p0 with unit direction d): P(s) = p0 + s d, the
 *    parameter is the signed arc length s from p0 (negative behind p0), ds/dt = 1, curvature 0.
 *  - POLYLINE (open path through 2..MARV_PATH_MAX_POINTS waypoints stored in the struct): the
 *    parameter is the arc length s in [0, length] from the first waypoint, ds/dt = 1. The
 *    curvature is 0 on every segment (corners are not smoothed; the tangent jumps at a corner;
 *    at a waypoint the tangent of the segment that starts there is reported, at the last
 *    waypoint the tangent of the last segment). End behaviour: a parameter outside [0, length]
 *    is clamped to the nearest end (point and tangent of that end), and the closest point of a
 *    query beyond an end is that end point (`marv_path_result.end` tells which end).
 *
 * Conventions of every evaluated point: the unit tangent points towards increasing t; the
 * signed curvature is positive when the path turns left (counter-clockwise) while t increases;
 * the cross-track error of a query point is positive when the query lies to the LEFT of the
 * tangent: e = (q - P) . n with n = (-ty, tx).
 *
 * Closest point: `marv_path_tracker` (caller-owned state) holds the current parameter.
 *  - marv_path_tracker_init() runs a GLOBAL search: LEMNISCATE 256 uniform samples of t over one
 *    period, then a safeguarded Newton refinement between the neighbours of the best sample;
 *    POLYLINE the exact projection on every segment; CIRCLE and LINE the exact closed form.
 *  - marv_path_track() runs a LOCAL search around the previous parameter, with a bounded cost:
 *    LEMNISCATE 9 samples in the parameter window [t_prev - h, t_prev + h] with
 *    h = clamp(window_s / (ds/dt at t_prev), pi/64, pi/8), then at most
 *    MARV_PATH_NEWTON_ITERS safeguarded Newton steps; POLYLINE the exact projection on the
 *    segments restricted to the arc-length window [s_prev - window_s, s_prev + window_s];
 *    CIRCLE and LINE have a unique closest point in closed form (no window, never lost; a
 *    query at the exact centre of the circle keeps the previous parameter).
 *    Branch continuity on the lemniscate: the window is a contiguous parameter interval around
 *    t_prev whose reach (including the shifts below) is at most pi/2, while the other branch
 *    through the crossing is pi away in t. So a query near the origin keeps following its own
 *    branch even when the other branch is closer: the tracker never jumps lobes at the crossing.
 *  - "Losing the path" (the local search falls back to the global search, result.relocated=1):
 *     (a) window boundary: the local minimum lies on the boundary of the window with the
 *         distance still decreasing outwards; the window is then re-centred on that boundary
 *         up to MARV_PATH_MAX_SHIFTS times (the point is merely running ahead); if the minimum
 *         is still on a boundary after the last shift, the path is lost -> global search.
 *     (b) rare global check: when the local distance exceeds `lost_distance` and at least
 *         `check_period` calls have passed since the last global search, a global search is
 *         run and its result replaces the local one only if its distance is smaller than
 *         MARV_PATH_RELOCATE_RATIO x the local distance (a far better branch exists).
 *    Criterion (b) never fires while the query is within `lost_distance` of its own branch,
 *    so it cannot cause a lobe jump at the crossing during normal following.
 *  - marv_path_tracker_relocate() forces a global search at any time.
 *
 * Progress: `progress` is the cumulative signed arc length travelled by the closest point since
 * marv_path_tracker_init() (+ when t increases). On closed curves it keeps growing across laps
 * (one lap = marv_path_length()). Every parameter change, a relocation included, adds the arc
 * length between the old and the new parameter, measured the short way (|dt| <= pi) on closed
 * curves; so on open paths progress = s - s_init exactly and on closed curves
 * progress = arc(t_init -> t) modulo one lap. The lemniscate arc length is integrated with
 * composite Simpson on ds/dt; the sum is Kahan-compensated so that many laps keep float accuracy.
 * In the fixed-point build (MARV_FIXED=1) progress saturates at +-32,767 m (the Q16.16 range:
 * 3,124 laps of the paper's a = 2 m lemniscate).
 *
 * Error codes: -200..-299 (below), plus MARV_E_NULL for a NULL required pointer. A failed
 * marv_path_init_*() leaves the path with type MARV_PATH_NONE (unusable); a failed call of the
 * tracker leaves the tracker unchanged.
 */
#ifndef MARV_PATH_H
#define MARV_PATH_H

#include <stddef.h>
#include <stdint.h>

#include "marv_types.h"

/** Maximum number of waypoints of a polyline. */
#define MARV_PATH_MAX_POINTS 32

/** Consecutive polyline waypoints closer than this [m] are a zero-length segment. Fixed point
 *  (MARV_FIXED=1): 1 cm = 655 LSB, so that a segment's unit direction is resolved to 1.1 mrad
 *  and 0.1 % in norm (at 1e-4 m, 7 LSB, it would be off by up to 0.1 rad and 7 %). */
#if MARV_FIXED
#define MARV_PATH_MIN_SEGMENT MARV_R(0.01)
#else
#define MARV_PATH_MIN_SEGMENT MARV_R(1e-4)
#endif

/** Largest size (lemniscate a, circle r) and |coordinate| (line point, waypoints) of a path
 *  [m]. Beyond it float32 positions are coarser than 6 cm, and far beyond it squared distances
 *  overflow (a = 1e28 m gave an infinite cross-track error: tests/fuzz, docs/fuzzing.md).
 *  Fixed point (MARV_FIXED=1, Q16.16 range +-32768): 60 m, so that the squared distance of two
 *  points of the extent square, at most 8 x 60^2 = 28,800 m^2, stays in range: the searches'
 *  squared-distance comparisons are unsaturated while the query is within 181 m of the path
 *  (hence everywhere in that square); the lemniscate's Simpson sum (<= 384 a) and lap sum
 *  (<= 128 a) stay in range as well. */
#if MARV_FIXED
#define MARV_PATH_MAX_EXTENT MARV_R(60.0)
#else
#define MARV_PATH_MAX_EXTENT MARV_R(1e6)
#endif

/** Samples of the global lemniscate search over one period. */
#define MARV_PATH_GLOBAL_SAMPLES 256
/** Samples of one local lemniscate window (spacing h/4). */
#define MARV_PATH_LOCAL_SAMPLES 9
/** Safeguarded Newton iterations of a refinement (bounded cost). */
#define MARV_PATH_NEWTON_ITERS 12
/** Re-centrings of the local window before the path is declared lost. */
#define MARV_PATH_MAX_SHIFTS 3
/** Criterion (b): the global result wins if its distance < ratio x local distance. */
#define MARV_PATH_RELOCATE_RATIO MARV_R(0.5)

/** Error codes of the path module. */
#define MARV_PATH_E_TYPE (-201)           /**< path not initialised / unknown type */
#define MARV_PATH_E_A (-202)              /**< lemniscate a <= 0 */
#define MARV_PATH_E_R (-203)              /**< circle r <= 0 */
#define MARV_PATH_E_NONFINITE (-204)      /**< a NaN/Inf parameter, waypoint, t or query point */
#define MARV_PATH_E_FEW_POINTS (-205)     /**< polyline with fewer than 2 waypoints */
#define MARV_PATH_E_MANY_POINTS (-206)    /**< polyline with more than MARV_PATH_MAX_POINTS */
#define MARV_PATH_E_ZERO_SEGMENT (-207)   /**< consecutive waypoints closer than MIN_SEGMENT */
#define MARV_PATH_E_ZERO_DIRECTION (-208) /**< line direction vector of norm < MARV_EPS */
#define MARV_PATH_E_TRACKER (-209)        /**< tracker not initialised, or on another path type */
#define MARV_PATH_E_WINDOW (-210)         /**< tracker config window_s not finite or <= 0 */
#define MARV_PATH_E_LOST_DISTANCE (-211)  /**< tracker config lost_distance not finite or <= 0 */
#define MARV_PATH_E_EXTENT (-212)         /**< a, r, a line point or a waypoint beyond
                                               MARV_PATH_MAX_EXTENT */

typedef enum {
    MARV_PATH_NONE = 0, /**< not initialised */
    MARV_PATH_LEMNISCATE = 1,
    MARV_PATH_CIRCLE = 2,
    MARV_PATH_LINE = 3,
    MARV_PATH_POLYLINE = 4
} marv_path_type;

/**
 * A path. Fill it only with marv_path_init_*(); treat every field as read-only afterwards.
 * Only the fields of the active type are meaningful.
 */
typedef struct {
    marv_path_type type;
    marv_real a;      /**< LEMNISCATE half-width [m] */
    marv_real r;      /**< CIRCLE radius [m] */
    marv_real x0;     /**< LINE point p0 [m] */
    marv_real y0;     /**< LINE point p0 [m] */
    marv_real dx;     /**< LINE unit direction */
    marv_real dy;     /**< LINE unit direction */
    uint32_t n;       /**< POLYLINE number of waypoints */
    marv_real px[MARV_PATH_MAX_POINTS]; /**< POLYLINE waypoints [m] */
    marv_real py[MARV_PATH_MAX_POINTS];
    marv_real s[MARV_PATH_MAX_POINTS];  /**< POLYLINE arc length at each waypoint, s[0] = 0 */
    marv_real length; /**< one lap (closed) / total (polyline) / 0 (infinite line) [m] */
} marv_path;

/** One evaluated point of a path. */
typedef struct {
    marv_real x;       /**< position [m] */
    marv_real y;       /**< position [m] */
    marv_real tx;      /**< unit tangent, towards increasing t */
    marv_real ty;      /**< unit tangent, towards increasing t */
    marv_real heading; /**< atan2(ty, tx) in (-pi, pi] [rad] */
    marv_real kappa;   /**< signed curvature [1/m], + = turning left as t increases */
    marv_real ds_dt;   /**< speed of the parameterisation, > 0 [m per unit of t] */
} marv_path_point;

/** Tuning of a tracker; see marv_path_tracker_default_config(). */
typedef struct {
    marv_real window_s;      /**< local window half-width [m of arc], default 0.75; > 0 */
    marv_real lost_distance; /**< criterion (b) distance [m], default 0.5; > 0 */
    uint32_t check_period;   /**< criterion (b) calls between global checks, default 20
                                  (0 = check at every call while beyond lost_distance) */
} marv_path_tracker_config;

/** Closest-point tracker state (caller-owned; read-only for the caller). */
typedef struct {
    marv_path_tracker_config cfg;
    marv_path_type type;   /**< type of the tracked path; MARV_PATH_NONE = not initialised */
    marv_real t;           /**< current parameter (wrapped to (-pi, pi] on closed curves) */
    marv_real progress;    /**< cumulative signed arc length since init [m] */
    marv_real progress_c;  /**< Kahan compensation of progress */
    uint32_t calls_since_global; /**< calls since the last global search (saturating) */
    uint32_t n_global;     /**< global searches since init, init included (diagnostic) */
} marv_path_tracker;

/** Result of a closest-point query. */
typedef struct {
    marv_real t;           /**< parameter of the closest point */
    marv_path_point pt;    /**< closest point with tangent, heading, curvature, ds/dt */
    marv_real distance;    /**< |q - P| >= 0 [m] */
    marv_real cross_track; /**< (q - P) . n, + when q is left of the tangent [m] (equals
                                +-distance except beyond a polyline end) */
    marv_real progress;    /**< cumulative signed arc length since init [m] */
    int relocated;         /**< 1 when this result comes from a global search, else 0 */
    int end;               /**< POLYLINE: -1 at the first, +1 at the last waypoint, else 0 */
} marv_path_result;

/**
 * Bernoulli lemniscate of half-width a (the paper uses a = 2 m), centred at the origin.
 * @return MARV_OK; MARV_E_NULL; MARV_PATH_E_NONFINITE (a NaN/Inf); MARV_PATH_E_A (a <= 0);
 *         MARV_PATH_E_EXTENT (a > MARV_PATH_MAX_EXTENT).
 */
int marv_path_init_lemniscate(marv_path *path, marv_real a);

/**
 * Circle of radius r centred at the origin, run counter-clockwise.
 * @return MARV_OK; MARV_E_NULL; MARV_PATH_E_NONFINITE; MARV_PATH_E_R (r <= 0);
 *         MARV_PATH_E_EXTENT (r > MARV_PATH_MAX_EXTENT).
 */
int marv_path_init_circle(marv_path *path, marv_real r);

/**
 * Infinite line through (x0, y0) with direction (dx, dy) (any non-zero length; normalised).
 * The parameter is the signed arc length from (x0, y0). Fixed point: the normalised direction's
 * norm is within 0.5 LSB / |(dx, dy)| of 1, so give a direction of norm >= 1 (as
 * marv_path_init_line_heading() does).
 * @return MARV_OK; MARV_E_NULL; MARV_PATH_E_NONFINITE; MARV_PATH_E_ZERO_DIRECTION;
 *         MARV_PATH_E_EXTENT (|x0| or |y0| > MARV_PATH_MAX_EXTENT).
 */
int marv_path_init_line(marv_path *path, marv_real x0, marv_real y0, marv_real dx, marv_real dy);

/**
 * Infinite line through (x0, y0) with direction heading [rad] (0 = +x, counter-clockwise).
 * @return MARV_OK; MARV_E_NULL; MARV_PATH_E_NONFINITE; MARV_PATH_E_EXTENT.
 */
int marv_path_init_line_heading(marv_path *path, marv_real x0, marv_real y0, marv_real heading);

/**
 * Open polyline through the n waypoints (x[k], y[k]), copied into the struct.
 * @return MARV_OK; MARV_E_NULL (path, x or y NULL); MARV_PATH_E_FEW_POINTS (n < 2);
 *         MARV_PATH_E_MANY_POINTS (n > MARV_PATH_MAX_POINTS); MARV_PATH_E_NONFINITE (a
 *         waypoint); MARV_PATH_E_EXTENT (a waypoint coordinate beyond MARV_PATH_MAX_EXTENT);
 *         MARV_PATH_E_ZERO_SEGMENT (two consecutive waypoints closer than
 *         MARV_PATH_MIN_SEGMENT).
 */
int marv_path_init_polyline(marv_path *path, const marv_real *x, const marv_real *y, size_t n);

/**
 * Evaluate the path at parameter t (any finite t; periodic types need no wrapping, polyline
 * clamps t to [0, length]).
 * @return MARV_OK; MARV_E_NULL; MARV_PATH_E_TYPE; MARV_PATH_E_NONFINITE (t).
 */
int marv_path_eval(const marv_path *path, marv_real t, marv_path_point *out);

/** Lap length (LEMNISCATE, CIRCLE), total length (POLYLINE), 0 for LINE or an invalid path. */
marv_real marv_path_length(const marv_path *path);

/** 1 for the closed curves (LEMNISCATE, CIRCLE, parameter period 2 pi), else 0. */
int marv_path_is_closed(const marv_path *path);

/** Fill cfg with the defaults: window_s 0.75 m, lost_distance 0.5 m, check_period 20. */
void marv_path_tracker_default_config(marv_path_tracker_config *cfg);

/**
 * Start tracking: global closest-point search for the query (qx, qy); progress = 0 and
 * out->relocated = 1 (the result of a global search).
 * @param cfg tuning, or NULL for the defaults (copied into the tracker).
 * @param out the result, may be NULL.
 * @return MARV_OK; MARV_E_NULL (tracker or path); MARV_PATH_E_TYPE; MARV_PATH_E_NONFINITE
 *         (query); MARV_PATH_E_WINDOW; MARV_PATH_E_LOST_DISTANCE.
 */
int marv_path_tracker_init(marv_path_tracker *tracker, const marv_path *path,
                           const marv_path_tracker_config *cfg, marv_real qx, marv_real qy,
                           marv_path_result *out);

/**
 * Track: local incremental closest-point search from the previous parameter (constant cost),
 * with the fallback to the global search described in the file comment. `path` must be the
 * path the tracker was initialised on (only its type is checked).
 * @param out the result, may be NULL.
 * @return MARV_OK; MARV_E_NULL; MARV_PATH_E_TYPE; MARV_PATH_E_TRACKER; MARV_PATH_E_NONFINITE.
 */
int marv_path_track(marv_path_tracker *tracker, const marv_path *path, marv_real qx,
                    marv_real qy, marv_path_result *out);

/**
 * Force a global re-search now (result.relocated = 1); progress continues (it adds the arc
 * length of the jump, the short way on closed curves).
 * @return as marv_path_track().
 */
int marv_path_tracker_relocate(marv_path_tracker *tracker, const marv_path *path, marv_real qx,
                               marv_real qy, marv_path_result *out);

#endif /* MARV_PATH_H */
