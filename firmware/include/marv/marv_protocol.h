/**
 * @file marv_protocol.h
 * @brief The marv CAN protocol: frame identifiers, pack/unpack of every frame, CRC-8, alive
 *        counters, the receiver-side frame checker and the drive's command watchdog.
 *
 * The single source of truth of the frame layouts is firmware/protocol/marv.dbc; this module
 * implements exactly that file (tests/python/test_protocol_dbc.py cross-checks it with
 * cantools in both directions) and docs/protocol.md explains it.
 *
 * Bus: classic CAN, standard 11-bit identifiers, 500 kbit/s recommended.
 *
 *   ID     name          sender      DLC  period   contents
 *   0x010  STOP          anyone        1  event    StopRequest (no CRC: `cansend vcan0 010#01`)
 *   0x100  WHEEL_CMD     controller    8  100 ms   left/right set-point mm/s, enable
 *   0x110  WHEEL_ODOM    drive         8   20 ms   left/right cumulative ticks (24 bit), status
 *   0x120  HITCH         encoders      8   20 ms   4 x 12-bit raw hitch counts, valid bits
 *   0x300  CTRL_STATUS1  controller    8  100 ms   fault bits, cross-track mm, u0ref mm/s, mode
 *   0x301  CTRL_STATUS2  controller    8  100 ms   omega0ref mrad/s, K1, ku, kw (0.002 steps)
 *   0x701  HEARTBEAT_CONTROLLER        8 1000 ms   node id, state, uptime ms
 *   0x702  HEARTBEAT_DRIVE             8 1000 ms
 *   0x703  HEARTBEAT_HITCH             8 1000 ms
 *
 * Common layout of every frame but STOP (bit numbers in the little-endian "Intel" order of the
 * DBC: bit k is bit k%8 of byte k/8; multi-byte signals are little-endian):
 *   bits  0..51  the frame's signals (unused bits are sent as 0 and ignored on receipt)
 *   bits 52..55  alive counter (high nibble of byte 6), +1 modulo 16 per frame sent
 *   byte  7      CRC-8/SAE-J1850 over the data ID and bytes 0..6 (marv_proto_frame_crc()).
 *
 * CRC-8/SAE-J1850 (also AUTOSAR "CRC8"): polynomial 0x1D, initial value 0xFF, no reflection,
 * final XOR 0xFF; check value of the ASCII string "123456789" is 0x4B. The frame CRC is
 * computed over 9 bytes: the data ID = the 11-bit identifier as two bytes, big-endian
 * ((id >> 8) & 0x07, id & 0xFF), then payload bytes 0..6. Including the identifier (as AUTOSAR
 * E2E does) makes a frame that arrives under a wrong identifier fail its CRC.
 *
 * Integer engineering units (the core converts floats outside this module; this module has no
 * floating point at all):
 *   speeds mm/s (int16 on the bus), angular rate mrad/s (int16), lengths mm (int16), ticks
 *   (24-bit wrapping), hitch counts (12 bit), gains in milli-units (12 bit on the bus in steps
 *   of 2 milli = 0.002, range 0..8.190).
 * Packing saturates every value to its field (documented per field); counters and tick counts
 * wrap instead (they are modular by nature). No input causes undefined behaviour.
 *
 * Error codes: -700..-799 (below), plus MARV_E_NULL and MARV_E_RANGE.
 */
#ifndef MARV_PROTOCOL_H
#define MARV_PROTOCOL_H

#include <stddef.h>
#include <stdint.h>

#include "marv_types.h"

/* ---------------------------------------------------------------- identifiers and constants */
#define MARV_PROTO_ID_STOP 0x010u
#define MARV_PROTO_ID_WHEEL_CMD 0x100u
#define MARV_PROTO_ID_WHEEL_ODOM 0x110u
#define MARV_PROTO_ID_HITCH 0x120u
#define MARV_PROTO_ID_CTRL_STATUS1 0x300u
#define MARV_PROTO_ID_CTRL_STATUS2 0x301u
#define MARV_PROTO_ID_HEARTBEAT_BASE 0x700u /**< heartbeat of node n: 0x700 + n, n = 1..127 */

#define MARV_PROTO_NODE_CONTROLLER 1u
#define MARV_PROTO_NODE_DRIVE 2u
#define MARV_PROTO_NODE_HITCH 3u

/** Heartbeat states. */
#define MARV_PROTO_STATE_BOOT 0u
#define MARV_PROTO_STATE_OPERATIONAL 1u
#define MARV_PROTO_STATE_STOPPED 2u /**< safe state: wheels stopped (stop, timeout, idle) */
#define MARV_PROTO_STATE_FAULT 3u

#define MARV_PROTO_DLC 8u             /**< DLC of every frame but STOP */
#define MARV_PROTO_COUNTER_MOD 16u    /**< alive counters are 4 bits */
#define MARV_PROTO_HITCH_MAX 4u       /**< hitch counts per HITCH frame */
#define MARV_PROTO_HITCH_COUNT_MAX 4095u
#define MARV_PROTO_TICKS_BITS 24u     /**< width of the WHEEL_ODOM tick counters */
#define MARV_PROTO_TICKS_MASK 0xFFFFFFu
#define MARV_PROTO_GAIN_MILLI_MAX 8190 /**< gains: 12 bits x 2 milli */
#define MARV_PROTO_FAULT_OTHER 0x8000u /**< CTRL_STATUS1 fault bit 15: OR of bits 15..31 */

/** The drive stops the wheels when no valid WHEEL_CMD arrived for this long. */
#define MARV_PROTO_CMD_TIMEOUT_MS 300u

/* ---------------------------------------------------------------- error codes */
#define MARV_PROTO_E_ID (-701)        /**< frame identifier is not the one expected */
#define MARV_PROTO_E_LEN (-702)       /**< wrong DLC */
#define MARV_PROTO_E_CRC (-703)       /**< CRC mismatch */
#define MARV_PROTO_E_REPEATED (-704)  /**< alive counter equal to the last accepted one */
#define MARV_PROTO_E_STALE (-705)     /**< alive counter behind the last accepted one */
#define MARV_PROTO_E_JUMP (-706)      /**< alive counter too far ahead (> max_delta) */
#define MARV_PROTO_E_UNKNOWN_ID (-707) /**< checker init: identifier not in the frame table */
#define MARV_PROTO_E_MAX_DELTA (-708) /**< checker init: max_delta not in 1..7 */
#define MARV_PROTO_E_TIMEOUT (-709)   /**< checker/watchdog init: timeout 0 or >= 2^31 ms */

/* ---------------------------------------------------------------- frames */
/** One classic CAN data frame (the transport adds flags and a time stamp). */
typedef struct {
    uint32_t id;     /**< identifier (11 bit for marv frames) */
    uint8_t len;     /**< DLC 0..8 */
    uint8_t data[8]; /**< payload; bytes beyond len are 0 when packed here */
} marv_can_frame;

/** Static description of a frame of the protocol (the DBC's messages). */
typedef struct {
    uint32_t id;
    const char *name;    /**< DBC message name */
    uint8_t len;         /**< DLC sent (STOP: 1; accepted 1..8) */
    uint8_t has_crc;     /**< 1: counter in bits 52..55 and CRC in byte 7 */
    uint32_t period_ms;  /**< nominal period, 0 = event-driven */
    uint32_t timeout_ms; /**< default receiver timeout (checker re-synchronisation) */
    uint8_t max_delta;   /**< default accepted counter step 1..max_delta (lost frames + 1) */
} marv_proto_frame_info;

/** Number of entries of the frame table. */
size_t marv_proto_frame_count(void);
/** Entry i (0..count-1) of the frame table, NULL beyond. */
const marv_proto_frame_info *marv_proto_frame_info_at(size_t i);
/** Entry of identifier id, NULL if id is not a marv frame. */
const marv_proto_frame_info *marv_proto_frame_info_find(uint32_t id);

/** STOP (0x010, DLC 1, no CRC/counter). Any non-zero request byte means stop. */
typedef struct {
    uint8_t request; /**< 1 = emergency stop; packing sends any non-zero value as 1 */
} marv_msg_stop;

/** WHEEL_CMD (0x100): wheel surface speed set-points. */
typedef struct {
    int32_t left_mm_s;  /**< saturated to -32768..32767 */
    int32_t right_mm_s; /**< saturated to -32768..32767 */
    uint8_t enable;     /**< non-zero = drive enabled (0 = stop with the wheels braked) */
    uint8_t counter;    /**< alive counter, low 4 bits used */
} marv_msg_wheel_cmd;

/** WHEEL_ODOM (0x110): cumulative encoder ticks and drive status. */
typedef struct {
    uint32_t left_ticks;   /**< low 24 bits sent (wrapping counter; estimator counter_bits 24) */
    uint32_t right_ticks;  /**< low 24 bits sent */
    uint8_t drive_enabled; /**< non-zero: motors enabled and following set-points */
    uint8_t cmd_timeout;   /**< non-zero: stopped because no valid command for 300 ms */
    uint8_t estop;         /**< non-zero: a STOP frame was received (latched by the drive) */
    uint8_t drive_fault;   /**< non-zero: drive or encoder fault */
    uint8_t counter;
} marv_msg_wheel_odom;

/** HITCH (0x120): raw absolute hitch encoder counts. Entry k is the hitch in front of trailer
 *  k+1 (gamma_{k+1}), as in marv_estimator. */
typedef struct {
    uint32_t count[MARV_PROTO_HITCH_MAX]; /**< saturated to 0..4095 */
    uint8_t valid;   /**< bit k set: count[k] is a valid reading; clear: error or no sensor */
    uint8_t counter;
} marv_msg_hitch;

/** CTRL_STATUS1 (0x300). */
typedef struct {
    uint32_t faults;        /**< bits 0..14 sent as they are, bit 15 = OR of bits 15..31 */
    int32_t cross_track_mm; /**< saturated to -32768..32767 */
    int32_t u0ref_mm_s;     /**< saturated to -32768..32767 */
    uint8_t mode;           /**< marv_mode, saturated to 0..15 */
    uint8_t counter;
} marv_msg_ctrl_status1;

/** CTRL_STATUS2 (0x301). Gains in milli-units, sent in steps of 2 milli (rounded half up),
 *  saturated to 0..8190; unpacking gives even values. */
typedef struct {
    int32_t w0ref_mrad_s; /**< saturated to -32768..32767 */
    int32_t k1_milli;
    int32_t ku_milli;
    int32_t kw_milli;
    uint8_t counter;
} marv_msg_ctrl_status2;

/** HEARTBEAT (0x700 + node_id). */
typedef struct {
    uint8_t node_id;    /**< 1..127 (packing rejects others with MARV_E_RANGE) */
    uint8_t state;      /**< MARV_PROTO_STATE_* */
    uint32_t uptime_ms; /**< wraps after 49.7 days */
    uint8_t counter;
} marv_msg_heartbeat;

/* ---------------------------------------------------------------- CRC and counters */
/** CRC-8/SAE-J1850 of len bytes (poly 0x1D, init 0xFF, xorout 0xFF; "123456789" -> 0x4B).
 *  data may be NULL only when len is 0. */
uint8_t marv_crc8_j1850(const uint8_t *data, size_t len);

/** The frame CRC: CRC-8/SAE-J1850 over (id >> 8) & 0x07, id & 0xFF, data[0..6]. */
uint8_t marv_proto_frame_crc(uint32_t id, const uint8_t data[7]);

/** Next alive counter value: (c + 1) mod 16. */
uint8_t marv_proto_counter_next(uint8_t c);

/* ---------------------------------------------------------------- pack / unpack
 * pack:   fill *f completely (id, len, all 8 data bytes). Returns MARV_OK or MARV_E_NULL
 *         (heartbeat: also MARV_E_RANGE for a node id outside 1..127).
 * unpack: check identifier, DLC and CRC, then fill *m. Returns MARV_OK, MARV_E_NULL,
 *         MARV_PROTO_E_ID, MARV_PROTO_E_LEN or MARV_PROTO_E_CRC; *m is untouched on error.
 *         The alive counter is returned, not judged: use a marv_proto_checker for that. */
int marv_proto_pack_stop(const marv_msg_stop *m, marv_can_frame *f);
int marv_proto_unpack_stop(const marv_can_frame *f, marv_msg_stop *m); /**< DLC 1..8 */
int marv_proto_pack_wheel_cmd(const marv_msg_wheel_cmd *m, marv_can_frame *f);
int marv_proto_unpack_wheel_cmd(const marv_can_frame *f, marv_msg_wheel_cmd *m);
int marv_proto_pack_wheel_odom(const marv_msg_wheel_odom *m, marv_can_frame *f);
int marv_proto_unpack_wheel_odom(const marv_can_frame *f, marv_msg_wheel_odom *m);
int marv_proto_pack_hitch(const marv_msg_hitch *m, marv_can_frame *f);
int marv_proto_unpack_hitch(const marv_can_frame *f, marv_msg_hitch *m);
int marv_proto_pack_ctrl_status1(const marv_msg_ctrl_status1 *m, marv_can_frame *f);
int marv_proto_unpack_ctrl_status1(const marv_can_frame *f, marv_msg_ctrl_status1 *m);
int marv_proto_pack_ctrl_status2(const marv_msg_ctrl_status2 *m, marv_can_frame *f);
int marv_proto_unpack_ctrl_status2(const marv_can_frame *f, marv_msg_ctrl_status2 *m);
int marv_proto_pack_heartbeat(const marv_msg_heartbeat *m, marv_can_frame *f);
/** Accepts identifiers 0x701..0x77F whose NodeId byte equals id - 0x700 (else E_ID). */
int marv_proto_unpack_heartbeat(const marv_can_frame *f, marv_msg_heartbeat *m);

/* ---------------------------------------------------------------- receiver-side checker */
/** Rejections counted by reason (each rejected frame counts in exactly one field). */
typedef struct {
    uint32_t accepted;
    uint32_t bad_id;   /**< fed a frame of another identifier */
    uint32_t bad_len;  /**< wrong DLC */
    uint32_t bad_crc;
    uint32_t repeated; /**< counter == last accepted (a frame sent twice, a stuck sender) */
    uint32_t stale;    /**< counter behind the last accepted (an old or replayed frame) */
    uint32_t jump;     /**< counter more than max_delta ahead (too many frames lost) */
    uint32_t resyncs;  /**< frames accepted without a counter check (first, after a timeout) */
    uint32_t missed;   /**< frames the counter says were skipped between two accepted frames
                            (d - 1 for each accepted frame with d > 1): frames lost on the way,
                            as far as a 4-bit counter can tell; not a rejection. A gap longer
                            than timeout_ms ends in a resync and is not counted here (see
                            `resyncs`): 0 missed and 1 resync is not "no frame lost" */
} marv_proto_rx_stats;

/**
 * Checker of one frame stream (one identifier). Checks, in this order: identifier, DLC, CRC,
 * alive counter. With d = (counter - last accepted counter) mod 16:
 *   d == 0 -> REPEATED;  1 <= d <= max_delta -> accepted;  max_delta < d < 8 -> JUMP;
 *   d >= 8 -> STALE (the counter is behind).
 * The first frame, and the first valid frame after timeout_ms without an accepted frame, are
 * accepted whatever their counter (re-synchronisation, counted in `resyncs`), so a restarted
 * sender is accepted again at the latest timeout_ms after its last accepted frame. Rejected
 * frames never change the reference counter or time. STOP (no CRC/counter) is checked for its
 * identifier and DLC 1..8 only. The fields are private except `stats`.
 */
typedef struct {
    uint32_t id;
    uint8_t has_crc;
    uint8_t len;
    uint8_t max_delta;
    uint8_t have_last;
    uint8_t last_counter;
    uint32_t last_ms;
    uint32_t timeout_ms;
    marv_proto_rx_stats stats;
} marv_proto_checker;

/**
 * @param max_delta 1..7: accepted counter steps (max_delta - 1 lost frames tolerated).
 * @param timeout_ms 1..2^31-1.
 * @return MARV_OK; MARV_E_NULL; MARV_PROTO_E_UNKNOWN_ID; MARV_PROTO_E_MAX_DELTA;
 *         MARV_PROTO_E_TIMEOUT. Statistics start at 0.
 */
int marv_proto_checker_init(marv_proto_checker *c, uint32_t id, uint8_t max_delta,
                            uint32_t timeout_ms);
/** Init with the frame table's max_delta and timeout_ms of id. */
int marv_proto_checker_init_default(marv_proto_checker *c, uint32_t id);
/**
 * Judge frame f received at now_ms (free-running ms clock, differences modulo 2^32).
 * @return MARV_OK (accepted; counted) or the reason it was rejected (counted):
 *         MARV_PROTO_E_ID, _LEN, _CRC, _REPEATED, _STALE, _JUMP; MARV_E_NULL (not counted).
 */
int marv_proto_checker_check(marv_proto_checker *c, const marv_can_frame *f, uint32_t now_ms);

/* ---------------------------------------------------------------- sample times */
/**
 * Sample-time reconstruction of a periodic stream from its alive counter. A receiver's time
 * stamp is the sample time plus a delay that is not constant: a sender, a bus or a USB-serial
 * adapter that stalls delivers frames late and then in a burst (measured: three WHEEL_ODOM
 * frames within 0.3 ms after a 53-ms gap). Velocities differentiated over receive stamps then
 * blow up (ds over 0.2 ms). The stamper rebuilds the sender's time grid instead: for each
 * ACCEPTED frame (after marv_proto_checker_check), with d = counter step (mod 16) and P the
 * stream's period,
 *     predicted = t_prev + d * P,   lag = rx - predicted   (signed),
 *     t = predicted + pull      when -max_lag <= lag <= max_lag, pull = +1 ms for
 *                               8 <= lag <= 2 P, else 0 (a slow pull, 5 % of a 20-ms period:
 *                               it follows a sender clock slower than ours; a frame later
 *                               than 2 P was delayed; a faster one is caught by the clip),
 *     t = rx                    when |lag| > max_lag, and for the first frame (re-anchor),
 * and finally t = min(t, rx): a sample is never later than its reception, so a stamp can
 * never look like it came from the future. Frames delivered late, in a burst, or processed
 * late by a stalled receiver keep their places on the grid (within 1 ms per frame).
 * max_lag must stay below 16 periods, the span a 4-bit counter can tell apart. All integer,
 * milliseconds modulo 2^32.
 */
typedef struct {
    uint32_t period_ms;
    uint32_t max_lag_ms;
    uint32_t t_ms;
    uint8_t have;
    uint8_t last_counter;
    uint32_t reanchors; /**< times the stamps were re-anchored to the receive time */
} marv_proto_stamper;

/** @return MARV_OK; MARV_E_NULL; MARV_E_RANGE (period 0 or > 10 s, max_lag 0 or >= 16
 *  periods). */
int marv_proto_stamper_init(marv_proto_stamper *s, uint32_t period_ms, uint32_t max_lag_ms);
/** Init with the frame table's period of id and max_lag = 14 periods; MARV_PROTO_E_UNKNOWN_ID
 *  for an identifier without a period (STOP). */
int marv_proto_stamper_init_default(marv_proto_stamper *s, uint32_t id);
/** The sample time of accepted frame f received at rx_ms (f's counter; see above). With s
 *  or f NULL: rx_ms. */
uint32_t marv_proto_stamper_update(marv_proto_stamper *s, const marv_can_frame *f,
                                   uint32_t rx_ms);

/* ---------------------------------------------------------------- command watchdog */
/**
 * The drive's command watchdog: feed it the time of every accepted WHEEL_CMD; it is expired
 * when none was fed yet, or when now_ms - last_feed_ms >= timeout_ms. Expiry latches until the
 * next feed, so a query more than 2^31 ms after the last feed cannot wrap back to "alive" once
 * any query has seen it expired; a now_ms slightly before the last feed (a receive time stamp
 * later than the caller's clock reading, difference >= 2^31 modulo 2^32) counts as not expired.
 */
typedef struct {
    uint32_t timeout_ms;
    uint32_t last_ms;
    uint8_t fed;
} marv_cmd_watchdog;

/** @return MARV_OK; MARV_E_NULL; MARV_PROTO_E_TIMEOUT (0 or >= 2^31). Starts expired. */
int marv_cmd_watchdog_init(marv_cmd_watchdog *w, uint32_t timeout_ms);
/** Record an accepted command at now_ms. */
void marv_cmd_watchdog_feed(marv_cmd_watchdog *w, uint32_t now_ms);
/** 1 when the wheels must be stopped (expired or w NULL), 0 otherwise. */
int marv_cmd_watchdog_expired(marv_cmd_watchdog *w, uint32_t now_ms);

#endif /* MARV_PROTOCOL_H */
