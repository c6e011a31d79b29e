/**
 * @file faults.h
 * @brief Fault injection of the simulator (issue 15, docs/faults.md): faults on the bus (live
 *        mode: lost, late, jittered, duplicated, corrupted and reordered frames in either
 *        direction, silent senders, STOP frames) and on the plant side (batch and live: stuck,
 *        noisy, jumping or invalid hitch encoders, wheel-tick counters started anywhere, a
 *        plant that differs from the controller's model). Deterministic for a given seed.
 *
 * A fault is written as one spec, the same text on the command line (`marv_sim --fault SPEC`,
 * repeatable) and in a scenario's "faults" object:
 *
 *     KIND[:KEY=VALUE[,KEY=VALUE...]]
 *
 * Times: `from`, `until`, `at` in seconds of the run's clock (live: from the controller's
 * first command; batch: simulated time); `every`, `len`, `phase`, `ms`, `jitter` in ms.
 * Directions (`dir`): `sensor` (WHEEL_ODOM and HITCH, the drive and encoders to the
 * controller), `cmd` (WHEEL_CMD, the controller to the drive), `both`.
 *
 *   loss:dir=D,p=P                 every frame lost with probability P
 *   burst:dir=D,every=MS,len=MS[,phase=MS]   every MS lose everything for len MS
 *   delay:dir=D,ms=MS[,jitter=MS]  every frame late by ms + U(-jitter, +jitter) (at least 0);
 *                                  the order of the frames is kept
 *   dup:dir=D,p=P                  a frame sent twice (back to back) with probability P
 *   corrupt:dir=D,p=P[,bits=N]     N (1..8, default 1) distinct data bits flipped
 *   reorder:dir=D,p=P              a frame held back and sent after the next frame with its
 *                                  identifier (at most 200 ms later)
 *   silent:frames=odom|hitch|all   the drive (odom), the hitch encoders or both stop sending
 *   stop:at=S                      a STOP frame on the bus at S (the drive latches it too)
 *   hitch:mode=stuck[,hitch=K]     the count frozen at its value at `from`
 *   hitch:mode=noise,std=C         Gaussian noise of C counts on every reading
 *   hitch:mode=jump,counts=C       the reading offset by C counts from `from` on (a step)
 *   hitch:mode=spike,counts=C,p=P  single readings off by C counts with probability P
 *   hitch:mode=invalid[,p=P]       the encoder reports invalid (all readings, or with P)
 *   ticks:left=N,right=N           the wheel-tick counters start at N (0..2^32-1)
 *   theta:scale=K                  the plant's eq. (12) parameters are K x the scenario's
 *   lengths:scale=K                the plant's trailer lengths L_i are K x the mission's
 *   hitch-offset:deg=D[,hitch=K]   the encoders' true zero is D degrees off the calibration
 *
 * Every bus and hitch fault also takes `from=S` and `until=S` (the window in which it acts;
 * default the whole run); `hitch=K` (1..4) picks one hitch, default every hitch.
 * Bus faults act in live mode only, from the run's start (the start-up lock is not
 * disturbed); `marv_sim batch` refuses them.
 *
 * Error codes -1400..-1449.
 */
#ifndef MARV_SIM_FAULTS_H
#define MARV_SIM_FAULTS_H

#include <stddef.h>
#include <stdint.h>

#include "marv/marv_protocol.h"
#include "marv_sim/plant.h"
#include "marv_sim/rng.h"
#include "marv_sim/sensors.h"

#ifdef __cplusplus
extern "C" {
#endif

#define MARV_SIM_FAULTS_E_SPEC (-1401) /**< a spec that does not parse (message in err) */
#define MARV_SIM_FAULTS_E_FULL (-1402) /**< more than MARV_SIM_FAULTS_MAX faults */
#define MARV_SIM_FAULTS_E_MODE (-1403) /**< a bus fault in batch mode, or a bad hitch index */

#define MARV_SIM_FAULTS_MAX 8
#define MARV_SIM_FAULT_SPEC_MAX 160 /**< longest canonical spec text */

typedef enum {
    MARV_SIM_FK_LOSS = 0,
    MARV_SIM_FK_BURST,
    MARV_SIM_FK_DELAY,
    MARV_SIM_FK_DUP,
    MARV_SIM_FK_CORRUPT,
    MARV_SIM_FK_REORDER,
    MARV_SIM_FK_SILENT,
    MARV_SIM_FK_STOP,
    MARV_SIM_FK_HITCH,
    MARV_SIM_FK_TICKS,
    MARV_SIM_FK_THETA,
    MARV_SIM_FK_LENGTHS,
    MARV_SIM_FK_HITCH_OFFSET,
    MARV_SIM_FK_COUNT
} marv_sim_fault_kind;

/** Directions of a bus fault (bits). */
#define MARV_SIM_DIR_SENSOR 1u
#define MARV_SIM_DIR_CMD 2u

/** Frames of `silent` (bits). */
#define MARV_SIM_SILENT_ODOM 1u
#define MARV_SIM_SILENT_HITCH 2u

typedef enum {
    MARV_SIM_HITCH_STUCK = 0,
    MARV_SIM_HITCH_NOISE,
    MARV_SIM_HITCH_JUMP,
    MARV_SIM_HITCH_SPIKE,
    MARV_SIM_HITCH_INVALID
} marv_sim_hitch_mode;

/** One fault; the fields a kind does not use stay 0. */
typedef struct {
    marv_sim_fault_kind kind;
    unsigned dirs;       /**< bus faults: MARV_SIM_DIR_* */
    unsigned frames;     /**< silent: MARV_SIM_SILENT_* */
    int hitch;           /**< 0: every hitch, else 1..4 */
    int mode;            /**< hitch: marv_sim_hitch_mode */
    int bits;            /**< corrupt: bits flipped per frame */
    int has_p;           /**< `p` given (hitch invalid: else every reading) */
    double from_s, until_s; /**< active in [from, until); until = HUGE_VAL: no end */
    double p;            /**< probability */
    double every_ms, len_ms, phase_ms; /**< burst */
    double ms, jitter_ms;             /**< delay */
    double value;        /**< noise std, jump/spike counts, scale, offset degrees */
    int has_left, has_right;
    uint32_t left, right; /**< ticks: start values */
} marv_sim_fault;

/** The faults of a run and the seed of their random draws. */
typedef struct {
    int n;
    uint64_t seed; /**< --fault-seed (default 1) */
    marv_sim_fault f[MARV_SIM_FAULTS_MAX];
} marv_sim_fault_set;

/** No faults, seed 1. */
void marv_sim_faults_default(marv_sim_fault_set *s);

/**
 * Parses one spec and appends it. Returns 0, MARV_SIM_FAULTS_E_SPEC or _E_FULL with a message
 * naming the spec and the problem in err, e.g.
 *   "fault 'loss:dir=sensor,p=2': p: must be a probability in [0, 1]".
 */
int marv_sim_faults_add(marv_sim_fault_set *s, const char *spec, char *err, size_t errlen);

/** The canonical spec of one fault (every key given or implied). Returns snprintf's value. */
int marv_sim_fault_format(const marv_sim_fault *f, char *buf, size_t n);

/** The name of a kind ("loss", ...; "?" out of range). */
const char *marv_sim_fault_kind_name(marv_sim_fault_kind k);

/** 1 for the kinds that act on the bus (live mode only). */
int marv_sim_fault_is_bus(marv_sim_fault_kind k);

/**
 * Checks the set against a run: `live` 0 refuses bus faults ("a bus fault: live mode only"),
 * hitch indices must be <= n_trailers. Returns 0 or MARV_SIM_FAULTS_E_MODE with a message.
 */
int marv_sim_faults_check(const marv_sim_fault_set *s, int live, int n_trailers, char *err,
                          size_t errlen);

/** The plant-model faults (theta, lengths) applied to the plant's parameters. */
void marv_sim_faults_apply_plant(const marv_sim_fault_set *s, marv_sim_plant_params *p);

/** The sensor-parameter faults (ticks start values, hitch offsets) applied. */
void marv_sim_faults_apply_sensors(const marv_sim_fault_set *s, marv_sim_sensor_params *p);

/** The true angle the hitch-offset faults add to hitch i's reading, rad (ideal sensors). */
double marv_sim_faults_hitch_offset(const marv_sim_fault_set *s, int i);

/* ------------------------------------------------------------------ hitch readings */

/** State of the hitch faults over a run (stuck counts, random draws). */
typedef struct {
    const marv_sim_fault_set *set;
    marv_sim_rng rng[MARV_SIM_FAULTS_MAX];
    int stuck_have[MARV_SIM_FAULTS_MAX][MARV_SIM_MAX_ELEMENTS];
    uint32_t stuck_count[MARV_SIM_FAULTS_MAX][MARV_SIM_MAX_ELEMENTS];
    uint32_t invalid_readings, altered_readings;
} marv_sim_hitch_faults;

void marv_sim_hitch_faults_init(marv_sim_hitch_faults *h, const marv_sim_fault_set *s);

/**
 * Applies the hitch faults active at run time t_s to one sample: counts[1..n] altered (modulo
 * counts_per_rev), *valid_bits (bit i-1 for hitch i) cleared for invalid readings.
 */
void marv_sim_hitch_faults_apply(marv_sim_hitch_faults *h, double t_s, int n,
                                 uint32_t counts_per_rev, uint32_t counts[],
                                 unsigned *valid_bits);

/* ------------------------------------------------------------------ the bus */

#define MARV_SIM_LINK_QUEUE 128
#define MARV_SIM_REORDER_HOLD_US 200000

/** What a faulty link did (per direction). */
typedef struct {
    uint32_t frames;     /**< frames that entered the link */
    uint32_t dropped;    /**< lost (loss + burst + queue overflow) */
    uint32_t burst_dropped;
    uint32_t duplicated;
    uint32_t corrupted;
    uint32_t delayed;    /**< released later than they entered */
    uint32_t reordered;  /**< held back behind their successor */
    uint32_t overflow;   /**< lost because the queue was full */
} marv_sim_link_stats;

/** One direction of the bus with its faults: frames in, frames out at their release times. */
typedef struct {
    const marv_sim_fault_set *set;
    unsigned dir;
    marv_sim_rng rng[MARV_SIM_FAULTS_MAX];
    struct {
        marv_can_frame f;
        int64_t release_us;
    } q[MARV_SIM_LINK_QUEUE];
    int head, n;
    int64_t last_release_us;
    int held;
    marv_can_frame held_f;
    int64_t held_since_us;
    marv_sim_link_stats st;
} marv_sim_link;

/** A link for direction `dir` (MARV_SIM_DIR_SENSOR or _CMD) with the set's faults. */
void marv_sim_link_init(marv_sim_link *l, const marv_sim_fault_set *s, unsigned dir);

/** A frame enters the link at now_us (any monotonic clock), run time t_s (for the windows). */
void marv_sim_link_push(marv_sim_link *l, const marv_can_frame *f, int64_t now_us, double t_s);

/** The next frame due at now_us: 1 (in *out) or 0. */
int marv_sim_link_pop(marv_sim_link *l, int64_t now_us, marv_can_frame *out);

/** When the next frame is due (INT64_MAX: nothing queued). */
int64_t marv_sim_link_next_us(const marv_sim_link *l);

/** 1 when the set's `silent` faults keep the sender of frame `id` quiet at run time t_s. */
int marv_sim_faults_silent(const marv_sim_fault_set *s, uint32_t id, double t_s);

/** The run time of the first `stop` fault at or after after_s (HUGE_VAL: none). */
double marv_sim_faults_next_stop(const marv_sim_fault_set *s, double after_s);

#ifdef __cplusplus
}
#endif

#endif /* MARV_SIM_FAULTS_H */
