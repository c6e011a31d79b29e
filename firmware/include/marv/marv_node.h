/**
 * @file marv_node.h
 * @brief The marv controller node: everything between the CAN frames and the controller core,
 *        the same code on every target (the Linux program marv_controller, the Cortex-M firmware
 *        marv_fw, the unit tests).
 *
 * A target gives the node every frame it receives and asks it, from time to time, for the
 * frames it must send now; the node tells it when to ask next. It has no OS, no heap, no clock
 * of its own: time is passed in as microseconds of one monotonic clock (uint64_t: no wrap in
 * practice), receive times in the same clock.
 *
 *   marv_node_init(&node, &cfg, now_us);
 *   loop:
 *     for each received frame:  marv_node_on_frame(&node, &frame, rx_us);
 *     n = marv_node_poll(&node, now_us, out, max, &next_us);   send out[0..n-1];
 *     sleep until a frame arrives or next_us.
 * A target that drains its receive queue before it polls gets the sensor-synchronised step
 * below at the earliest moment; polling late only delays it.
 *
 * What the node owns (one place for each rule):
 *  - the receive checkers of WHEEL_ODOM and HITCH (DLC, CRC, alive counter; counted per reason,
 *    marv_proto_checker) and the sample-time stampers (the sensors' 20-ms grid rebuilt from the
 *    counters, marv_proto_stamper; `rx_sample_times` uses the receive times instead, only to
 *    show what bursts of late frames do). A HITCH frame without the valid bit of every hitch in
 *    use is no reading (counted in `hitch_invalid`): it goes stale and the supervisor stops.
 *  - the STOP latch: a STOP frame (any non-zero request), or a WHEEL_ODOM that reports the
 *    drive's latched emergency stop or a drive fault, latches a stop request; the controller then
 *    ends the mission (STOPPING: zero command until standstill, then DONE). Nothing clears it
 *    but marv_node_init().
 *  - the start: the node waits for the first WHEEL_ODOM and HITCH frames, then, with sensor
 *    synchronisation, for one more fresh pair (at most `lock_timeout_us`), and starts the
 *    control clock (the epoch) when it is complete: the estimator starts from the newest
 *    counters then, and the steps are locked to the sensors' phase. Without any sensor frame for `startup_timeout_us`
 *    the node reports it (marv_node_status.startup_timeout) and keeps waiting.
 *  - the sensor-synchronised step k at deadline D_k = epoch + k P (P the control period):
 *    frames received before D_k - `sync_lead_us` are taken as they come; the step runs as soon
 *    as a WHEEL_ODOM and a HITCH frame received at or after D_k - lead have both been accepted,
 *    and at the latest at D_k + `sync_window_us` (a sensor that went quiet: the step runs with
 *    what there is, and the supervisor's stale rule decides). With sync_window_us = 0 the step
 *    runs at D_k (free-running). Step 0 runs at the epoch. When the target could not poll for
 *    more than a period (an overrun), the missed steps are skipped (counted), never run back to
 *    back on old data. The deadlines follow the sensors' phase: after a step on a fresh pair
 *    that completed e before or after its deadline, every later deadline moves by e / 4 (at
 *    most 2 ms a step; status.phase_us sums it), so the pairs settle on the deadlines, in the
 *    middle of the window, whatever phase the start had (a lock pair that came in a burst,
 *    e.g. queued in a serial line before the node listened) and whatever the drift between the
 *    node's clock and the sensors' (crystals: 50 ppm is 5 ms in 100 s). The controller's
 *    clock (sample and step times) stays on the epoch: only the schedule moves.
 *  - the stale-sensor rule is the supervisor's (cfg.ctrl.sup.stale_periods): the node hands it
 *    the sample times, and which sensors are new in each step.
 *  - the frames out, each with its own alive counter: after every step WHEEL_CMD (the command,
 *    enable = the controller's), CTRL_STATUS1, CTRL_STATUS2; HEARTBEAT_CONTROLLER every second
 *    from init (state BOOT before the start, OPERATIONAL, FAULT when the controller is in FAULT,
 *    STOPPED once ended); at the end `stop_frames` disabled zero WHEEL_CMD frames and a STOPPED
 *    heartbeat. The drive's own watchdog (MARV_PROTO_CMD_TIMEOUT_MS) stops the wheels when
 *    commands stop coming; the node counts the WHEEL_ODOM frames in which the drive reports
 *    such a timeout while the node is running (`drive_timeouts`).
 *  - what the drive's status says about the run (docs/faults.md): a drive that reports its
 *    command timeout (CmdTimeout: it was following enabling commands and they stopped) for
 *    MARV_NODE_DRIVE_TIMEOUT_US while the node commands it enabled is not getting the
 *    commands: the node latches MARV_FAULT_DRIVE_TIMEOUT (shorter stops, one or three lost
 *    commands, are ridden through and counted). A drive that reports it before the start
 *    was left by a controller that died mid-run (this one is its restart): the vehicle is not
 *    at the mission's start pose and must not move by itself, so the node starts the clock,
 *    locked on the sensors, but latches MARV_FAULT_INTERRUPTED at once (zero disabled
 *    commands, Mode FAULT, heartbeat FAULT) unless `ack_interrupted` says an operator has
 *    checked the vehicle. `start_holdoff_us` keeps the start at least that long after init,
 *    so that a drive still following a controller that died just before this one started has
 *    timed out by then and says so.
 *  - the end: after `max_steps` steps (0: never), or marv_node_shutdown() (a signal, a button).
 *
 * Protocol facts the node applies to the controller configuration it is given: the estimator
 * counts 24-bit wheel ticks (MARV_PROTO_TICKS_BITS) and its tick-step plausibility limit stays
 * below half of that range.
 *
 * Error codes: -900..-949.
 */
#ifndef MARV_NODE_H
#define MARV_NODE_H

#include <stddef.h>
#include <stdint.h>

#include "marv_controller.h"
#include "marv_protocol.h"
#include "marv_types.h"

#define MARV_NODE_E_SYNC (-901)      /**< sync_window_us > 100 ms, sync_lead_us > 50 ms, or
                                          window + lead + 4 ms >= the period (a step that
                                          waited for the window must stay in its period) */
#define MARV_NODE_E_TIMEOUT (-902)   /**< lock_timeout_us or startup_timeout_us is 0 */
#define MARV_NODE_E_STOP_FRAMES (-903) /**< stop_frames not in 1..MARV_NODE_MAX_STOP_FRAMES */
#define MARV_NODE_E_PERIOD (-904)    /**< the control period is not 1..10000 ms */
#define MARV_NODE_E_NOT_INIT (-905)  /**< a call before a successful marv_node_init() */
#define MARV_NODE_E_HITCH_INVALID (-906) /**< on_frame: a HITCH frame without every valid bit */
#define MARV_NODE_E_START (-907)     /**< the controller rejected the start (see status.ctrl_rc) */
#define MARV_NODE_E_HOLDOFF (-908)   /**< start_holdoff_us > 10 s */

/** marv_node_on_frame(): the frame is not for this node (another identifier); not an error. */
#define MARV_NODE_IGNORED 1

/** A drive that reports its command timeout this long while commanded: a fault (> 3 lost
 *  commands in a row at the 100-ms period; one to three stop a drive for at most ~100 ms). */
#define MARV_NODE_DRIVE_TIMEOUT_US 150000u

#define MARV_NODE_MAX_STOP_FRAMES 8u
#define MARV_NODE_OUTBOX 12u /**< frames a node can have waiting to be sent */
#define MARV_NODE_HEARTBEAT_US 1000000u

typedef struct {
    marv_controller_config ctrl;  /**< the controller (marv_mission_controller_config()) */
    marv_pose start_tractor;      /**< the known start pose (marv_mission_start_pose()) */
    marv_real start_gamma[MARV_MAX_TRAILERS + 1]; /**< [1..N] */
    uint32_t max_steps;           /**< end after this many control steps; 0 = never */
    uint32_t sync_window_us;      /**< default 25000 (a little more than the sensor period);
                                       0 = free-running; at most 100000 */
    uint32_t sync_lead_us;        /**< default 10000 (half the sensor period); at most 50000 */
    uint32_t lock_timeout_us;     /**< default 200000 */
    uint32_t startup_timeout_us;  /**< default 10000000 */
    uint8_t rx_sample_times;      /**< 1: sample time = receive time (diagnostics only) */
    uint8_t stop_frames;          /**< disabled WHEEL_CMD frames sent at the end, default 3 */
    uint8_t ack_interrupted;      /**< 1: start although the drive reported a command timeout
                                       before the start (an operator acknowledged the
                                       interrupted run); default 0: MARV_FAULT_INTERRUPTED */
    uint32_t start_holdoff_us;    /**< no start earlier than this after init (default 0;
                                       marv_controller: 400 ms, beyond the drive's 300-ms
                                       command timeout); at most 10 s */
} marv_node_config;

typedef enum {
    MARV_NODE_WAITING = 0, /**< no WHEEL_ODOM + HITCH pair yet */
    MARV_NODE_LOCKING = 1, /**< waiting for the fresh pair that starts the clock */
    MARV_NODE_RUNNING = 2, /**< stepping */
    MARV_NODE_ENDED = 3    /**< the end frames were handed out; heartbeats STOPPED only */
} marv_node_state;

/** What a target may want to show (all counters since init). */
typedef struct {
    marv_node_state state;
    uint8_t startup_timeout;   /**< 1: no sensor frame within startup_timeout_us of init */
    uint8_t stop_latched;      /**< 1: a STOP frame (or the drive's estop/fault) was seen */
    uint8_t stop_source;       /**< 1 STOP frame, 2 drive estop, 3 drive fault (the first) */
    uint8_t start_failed;      /**< 1: the controller refused the start (ctrl_rc says why);
                                    the node ended at once */
    uint32_t steps;            /**< control steps run */
    uint32_t skipped_periods;  /**< periods skipped after overruns */
    uint32_t sync_timeouts;    /**< steps run at the window's end without a fresh pair */
    uint32_t hitch_invalid;    /**< HITCH frames without every valid bit */
    uint32_t drive_timeouts;   /**< WHEEL_ODOM frames reporting the drive's command timeout */
    uint8_t drive_timeout_before_start; /**< 1: a WHEEL_ODOM before the start reported it */
    uint8_t start_refused;     /**< 1: MARV_FAULT_INTERRUPTED latched at the start */
    uint8_t drive_timeout_latched; /**< 1: MARV_FAULT_DRIVE_TIMEOUT latched while running */
    uint32_t ignored;          /**< frames of other identifiers */
    uint32_t outbox_dropped;   /**< frames lost because the outbox was full (0 with a sane max) */
    int ctrl_rc;               /**< the last step's return code (MARV_OK or a rejection) */
    uint64_t epoch_us;         /**< start of the control clock (valid once RUNNING) */
    int32_t phase_us;          /**< how far the deadlines moved after the sensors' phase */
    uint64_t last_deadline_us; /**< deadline of the last step */
    uint64_t last_step_us;     /**< when the last step ran */
} marv_node_status;

/** A millisecond clock over the node's microseconds: floor((t - origin) / 1000) modulo 2^32,
 *  with 32-bit divisions only (the base moves forward in whole milliseconds every ~35 min). */
typedef struct {
    uint64_t base_us;
    uint32_t base_ms;
} marv_node_ms_clock;

/** The node. All fields are private except through the accessors below; the caller owns it. */
typedef struct {
    marv_node_config cfg;
    marv_controller ctrl;
    marv_controller_outputs out;
    marv_proto_checker chk_odom;
    marv_proto_checker chk_hitch;
    marv_proto_stamper st_odom;
    marv_proto_stamper st_hitch;
    marv_node_status st;
    uint64_t boot_us;
    uint64_t next_hb_us;
    uint64_t lock_until_us;
    uint64_t sched_us;                 /**< the schedule's origin: epoch + the phase moves */
    uint8_t just_skipped;              /**< the next step follows an overrun */
    uint64_t odom_rx_us;               /**< receive time of the newest accepted frames */
    uint64_t hitch_rx_us;              /**< receive time of the newest accepted frames */
    uint32_t period_us;
    uint32_t k;                        /**< index of the next step */
    uint32_t n_odom;                   /**< accepted frames */
    uint32_t n_hitch;                  /**< accepted frames */
    uint32_t lock_n_odom;
    uint32_t lock_n_hitch;
    uint64_t last_rx_us;               /**< the receive clock never goes backwards */
    marv_node_ms_clock clk_boot;            /**< checkers' ms (from init), controller's ms */
    marv_node_ms_clock clk_epoch;           /**< checkers' ms (from init), controller's ms */
    uint32_t ticks[2];
    uint32_t hitch[MARV_MAX_TRAILERS + 1];
    uint32_t odom_ms;                  /**< sample times (controller clock) */
    uint32_t hitch_ms;                 /**< sample times (controller clock) */
    uint8_t have_odom;
    uint8_t have_hitch;
    uint8_t new_odom;
    uint8_t new_hitch;
    uint8_t shutdown;
    uint8_t ending_sent;
    uint8_t dt_active;                 /**< the drive reports its command timeout ... */
    uint64_t dt_since_us;              /**< ... since this receive time */
    uint32_t trip;                     /**< fault bits to latch at the next step */
    uint8_t c_cmd;
    uint8_t c_st1;
    uint8_t c_st2;
    uint8_t c_hb;
    marv_can_frame outbox[MARV_NODE_OUTBOX];
    uint32_t out_head;
    uint32_t out_n;
    int ready;
} marv_node;

/** Defaults: marv_controller_default_config() (the paper), start pose 0, the timings above. */
int marv_node_default_config(marv_node_config *cfg);

/** The default sync window and lead for cfg->ctrl.period_ms: 25 ms and 10 ms, or a quarter
 *  and a tenth of periods shorter than 100 ms. Call after setting the controller's period.
 *  @return MARV_OK, MARV_E_NULL, MARV_NODE_E_PERIOD. */
int marv_node_fit_sync(marv_node_config *cfg);

/** The control steps of `seconds` at `period_ms`, rounded up (the max_steps of a mission of
 *  that length). @return MARV_OK, MARV_E_NULL, MARV_E_RANGE (not finite, <= 0, period 0, or
 *  more than 4e9 steps). */
int marv_node_steps_for(marv_real seconds, uint32_t period_ms, uint32_t *steps);

/**
 * Validates the configuration (the node's codes, then the controller's own: the controller is
 * initialised once with the start pose to check it) and resets the node at `now_us`.
 * @return MARV_OK, MARV_E_NULL, MARV_NODE_E_*, or the controller's/modules' init code.
 */
int marv_node_init(marv_node *node, const marv_node_config *cfg, uint64_t now_us);

/**
 * One received frame, received at `rx_us` (the node's clock; a stamp later than the node's
 * newest is fine, an earlier one is clamped so that the receive clock never runs backwards).
 * @return MARV_OK (accepted and used), MARV_NODE_IGNORED (not a frame for the node), or why it
 *         was rejected: the checker's code (MARV_PROTO_E_LEN, _CRC, _REPEATED, _STALE, _JUMP,
 *         counted in the checker's stats), MARV_NODE_E_HITCH_INVALID, MARV_E_NULL,
 *         MARV_NODE_E_NOT_INIT. A STOP frame returns MARV_OK (latched) or its unpack error.
 */
int marv_node_on_frame(marv_node *node, const marv_can_frame *frame, uint64_t rx_us);

/**
 * The frames to send now (up to `max`, in order), and in *next_us the time at which to poll
 * again at the latest (a frame arriving earlier may make a step due earlier: poll after it).
 * Frames that did not fit stay queued, and *next_us is then `now_us`.
 * @return the number of frames written (>= 0), MARV_E_NULL or MARV_NODE_E_NOT_INIT.
 */
int marv_node_poll(marv_node *node, uint64_t now_us, marv_can_frame *out, size_t max,
                   uint64_t *next_us);

/** End now: the next poll hands out the end frames (disabled zero commands, STOPPED). */
void marv_node_shutdown(marv_node *node);

/** 1 once the node has ended and every end frame was handed out. */
int marv_node_finished(const marv_node *node);

/** The node's status (NULL for NULL). */
const marv_node_status *marv_node_get_status(const marv_node *node);

/** The last step's controller outputs (NULL for NULL or before the first step). */
const marv_controller_outputs *marv_node_last_outputs(const marv_node *node);

/** Receive statistics of WHEEL_ODOM (which = 0) and HITCH (which = 1); NULL otherwise. */
const marv_proto_rx_stats *marv_node_rx_stats(const marv_node *node, int which);

#endif /* MARV_NODE_H */
