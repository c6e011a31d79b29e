/**
 * @file marv_slcan.h
 * @brief SLCAN (Lawicel ASCII) dialect of the project, stored once: frame lines, a byte-stream
 *        line receiver, and the device (adapter) side that answers a host's commands.
 *
 * Used by the Linux port (firmware/port/linux/slcan.c: host role towards an adapter, and the
 * device role for `slcand`) and by the Cortex-M port, which is the SLCAN *device* on its UART
 * (firmware/port/cortex-m/src/slcan_echo_main.c). Pure C99, no heap, no globals; all state is
 * in structs the caller owns.
 *
 * ## Lines
 * Every line ends with '\r' (a '\n' is accepted as well). Frames:
 *
 *     t iii l dd..        standard data frame: 3 hex digits id (<= 0x7FF), DLC '0'..'8',
 *                         2 hex digits per data byte
 *     T iiiiiiii l dd..   extended data frame: 8 hex digits id (<= 0x1FFFFFFF)
 *     r iii l             standard remote request (DLC, no data)
 *     R iiiiiiii l        extended remote request
 *
 * (written without the spaces), optionally followed by a 4-hex-digit time stamp (ms). Hex digits
 * are accepted in either case and written in upper case. Example: id 0x110, DLC 8, bytes 01..08
 * is "t11080102030405060708\r".
 *
 * ## Device answers (Lawicel): '\r' = OK, BEL (0x07) = error
 * | line        | closed channel                      | open channel            |
 * |-------------|-------------------------------------|-------------------------|
 * | Sn (n 0..8) | bit rate 10k,20k,50k,100k,125k,250k,500k,800k,1M; '\r' | BEL  |
 * | sXXYY       | SJA1000 BTR0/BTR1 bit timing; '\r'  | BEL                     |
 * | O           | open (needs a bit rate); '\r', else BEL | BEL (already open)  |
 * | L           | open listen-only (same rules as O)  | BEL                     |
 * | C           | '\r' (nothing to close)             | close; '\r'             |
 * | t T r R     | BEL (channel closed)                | frame, no answer ("z\r" / "Z\r"
 * |             |                                     | with MARV_SLCAN_DEV_ACK_FRAMES);
 * |             |                                     | BEL when opened listen-only (L) |
 * | V           | "Vhhss\r" hardware/software version, any state                |
 * | v           | "vhhss\r" the same digits, any state                           |
 * | N           | "Nssss\r" serial number, any state                             |
 * | F           | "Fxx\r" status flags (then cleared), any state                 |
 * | Zn (n 0/1)  | time stamps off/on; '\r'            | BEL                     |
 * | X1          | auto-poll on (the only mode); '\r'  | BEL                     |
 * | Wn (hex)    | filter mode, stored; '\r'           | BEL                     |
 * | Mxxxxxxxx   | acceptance code, stored; '\r'       | BEL                     |
 * | mxxxxxxxx   | acceptance mask, stored; '\r'       | BEL                     |
 * | empty line  | ignored, no answer (hosts send "\r\r\r" to flush)              |
 * | anything else (X0 polling, P, A, U baud change, Q auto-start, unknown, wrong arguments) | BEL |
 *
 * Choices where adapters differ (documented, tested in tests/unit/test_slcan_codec.c):
 *  - The channel starts closed (as a Lawicel adapter at power-up) unless the configuration says
 *    MARV_SLCAN_DEV_START_OPEN. Frames from the host are accepted only while open (O; with L
 *    they are refused with BEL), and frames towards the host are formatted only while open or
 *    listen-only (marv_slcan_device_format returns MARV_SLCAN_E_CLOSED otherwise).
 *  - "C" on a closed channel answers OK, not BEL: slcand and python-can send "C" first
 *    unconditionally, so an error there only produces noise.
 *  - V, v, N and F answer in any state (Lawicel restricts F to an open channel).
 *  - Acceptance code/mask and filter mode are stored but not applied: the device forwards every
 *    frame; the host filters in software (the Linux transport does).
 *  - A frame line with garbage in front of it ("xx t1001AA") is accepted from its first
 *    frame-start letter on (the skipped bytes are reported), as the Linux transport always did.
 *
 * ## Line receiver (marv_slcan_rx)
 * Bytes in, one event out at a time: a complete line (the terminator removed), a BEL, or the end
 * of an over-long line. A line may arrive split over any number of feeds, several lines may come
 * in one feed. Over-long lines (more than MARV_SLCAN_LINE_MAX - 1 characters) are discarded up
 * to the next terminator and counted; to resynchronise quickly after a lost terminator a
 * frame-start letter (t, T, r, R) ends the discarding and starts a new line, and when a line
 * overflows, the part from its last frame-start letter on is kept (the bytes before it are
 * garbage). An empty line ended by '\r' is reported (a host reads it as the OK answer); an empty
 * line ended by '\n' is not, so "\r\n" gives one line.
 *
 * Error codes: -860..-879 (below), plus MARV_E_NULL.
 */
#ifndef MARV_SLCAN_H
#define MARV_SLCAN_H

#include <stddef.h>
#include <stdint.h>

#include "marv/marv_protocol.h"
#include "marv/marv_types.h"

/* ---------------------------------------------------------------- error codes */
#define MARV_SLCAN_E_TYPE (-861)        /**< line does not start with t, T, r or R */
#define MARV_SLCAN_E_LENGTH (-862)      /**< wrong line length (missing/extra digits) */
#define MARV_SLCAN_E_HEX (-863)         /**< a character that should be a hex digit is not */
#define MARV_SLCAN_E_ID (-864)          /**< id wider than 11 bits ('t', 'r') or 29 bits */
#define MARV_SLCAN_E_DLC (-865)         /**< DLC character not '0'..'8' */
#define MARV_SLCAN_E_BUFFER (-866)      /**< output buffer too small */
#define MARV_SLCAN_E_FRAME (-867)       /**< frame to format: len > 8 or id > 0x1FFFFFFF */
#define MARV_SLCAN_E_COMMAND (-868)     /**< unknown command or malformed argument */
#define MARV_SLCAN_E_STATE (-869)       /**< command not allowed now (S/O/L/Z.. while open, O/L
                                             without a bit rate) */
#define MARV_SLCAN_E_CLOSED (-870)      /**< frame while the channel is closed */
#define MARV_SLCAN_E_LISTEN_ONLY (-871) /**< frame from the host while opened with L */
#define MARV_SLCAN_E_UNSUPPORTED (-872) /**< known Lawicel command this device does not do */
#define MARV_SLCAN_E_SERIAL (-873)      /**< device init: serial not 4 characters 0-9 A-Z a-z */
#define MARV_SLCAN_E_BITRATE (-874)     /**< device init: bitrate_code not -1..8, or
                                             START_OPEN without a bit rate */
#define MARV_SLCAN_E_OPTIONS (-875)     /**< device init: unknown option bits */
#define MARV_SLCAN_E_TIMESTAMP (-876)   /**< time stamp > 0xFFFF */

/* ---------------------------------------------------------------- frames */
/** Frame flags (the Linux transport's MARV_CAN_F_EXT / MARV_CAN_F_RTR are these values). */
#define MARV_SLCAN_F_EXT 0x01u /**< 29-bit identifier ('T', 'R') */
#define MARV_SLCAN_F_RTR 0x02u /**< remote request ('r', 'R') */

/** Characters of the longest frame line without terminator: 'T' + 8 + 1 + 16 + 4 = 30. */
#define MARV_SLCAN_FRAME_CHARS_MAX 30u
/** Buffer size that holds every line this module writes (with '\r' and the NUL). */
#define MARV_SLCAN_OUT_MAX 32u

/**
 * Format f as a frame line with its '\r' (and a NUL after it) into buf.
 * flags: MARV_SLCAN_F_EXT (also implied by id > 0x7FF), MARV_SLCAN_F_RTR; other bits ignored.
 * @return the length without the NUL; 0 if f or buf is NULL, f->len > 8, f->id > 0x1FFFFFFF, or
 *         n is too small (n must be the length + 1).
 */
size_t marv_slcan_format(const marv_can_frame *f, uint32_t flags, char *buf, size_t n);

/** The same with a 4-hex-digit time stamp before the '\r'; 0 also when ts > 0xFFFF. */
size_t marv_slcan_format_ts(const marv_can_frame *f, uint32_t flags, uint32_t ts, char *buf,
                            size_t n);

/**
 * Decode one frame line (without its terminator, exactly len characters).
 * @param f         filled on success (data bytes beyond len are 0; RTR: all data 0)
 * @param flags     may be NULL; MARV_SLCAN_F_EXT / MARV_SLCAN_F_RTR on success
 * @param timestamp may be NULL; the time-stamp suffix 0..0xFFFF, or -1 when there is none
 * @return MARV_OK, MARV_E_NULL (line or f), MARV_SLCAN_E_LENGTH, _TYPE, _HEX, _ID or _DLC;
 *         nothing is written on error.
 */
int marv_slcan_decode(const char *line, size_t len, marv_can_frame *f, uint32_t *flags,
                      int32_t *timestamp);

/** Predicate form of marv_slcan_decode (the Linux port's historical API): 1 = a valid frame
 *  line (f and flags, which may be NULL, filled), 0 = not. */
int marv_slcan_parse(const char *line, size_t len, marv_can_frame *f, uint32_t *flags);

/**
 * A frame somewhere in a line: decode at offset 0, else from each later frame-start letter.
 * @param skipped may be NULL; the offset the frame was found at (garbage in front of it)
 * @return MARV_OK, MARV_E_NULL, or the code of the decode at offset 0 when no offset works.
 */
int marv_slcan_scan(const char *line, size_t len, marv_can_frame *f, uint32_t *flags,
                    size_t *skipped);

/** Lawicel S-command digit of a CAN bit rate (10k..1M -> 0..8), -1 if it has none. */
int marv_slcan_bitrate_code(uint32_t bitrate);
/** Bit rate of an S-command digit 0..8; 0 for any other value. */
uint32_t marv_slcan_bitrate_of_code(int code);

/* ---------------------------------------------------------------- line receiver */
/** Line buffer size: lines up to MARV_SLCAN_LINE_MAX - 1 characters (valid ones have <= 30). */
#define MARV_SLCAN_LINE_MAX 40u

/** Events of marv_slcan_rx_feed. */
#define MARV_SLCAN_RX_NONE 0     /**< every byte consumed, no line complete yet */
#define MARV_SLCAN_RX_LINE 1     /**< rx->line holds a complete line of rx->len characters */
#define MARV_SLCAN_RX_BEL 2      /**< a BEL byte (the peer's error answer); partial line dropped */
#define MARV_SLCAN_RX_OVERLONG 3 /**< terminator of an over-long line that was discarded */

typedef struct {
    char line[MARV_SLCAN_LINE_MAX]; /**< the line (NUL-terminated) after MARV_SLCAN_RX_LINE */
    size_t len;                     /**< its length; while assembling: characters so far */
    int discarding;                 /**< inside an over-long line */
    int complete;                   /**< line[] holds a reported line (reset by the next feed) */
    uint32_t lines;                 /**< lines reported */
    uint32_t overlong;              /**< times a line overflowed the buffer */
    uint32_t bels;                  /**< BEL bytes */
    uint32_t garbage_bytes;         /**< bytes dropped: over-long parts, partial lines at BEL */
} marv_slcan_rx;

/** Empty receiver, counters 0. MARV_OK or MARV_E_NULL. */
int marv_slcan_rx_init(marv_slcan_rx *rx);

/**
 * Consume bytes until the first event (or all of them).
 * @param data  n bytes (may be NULL when n == 0)
 * @param used  receives the number of bytes consumed (the event's byte included); the caller
 *              feeds the rest again after handling the event
 * @return MARV_SLCAN_RX_NONE, _LINE, _BEL, _OVERLONG, or MARV_E_NULL (rx/used NULL, or data
 *         NULL with n > 0). After _LINE the line stays valid until the next call.
 */
int marv_slcan_rx_feed(marv_slcan_rx *rx, const uint8_t *data, size_t n, size_t *used);

/* ---------------------------------------------------------------- device side */
/** Status flag bits of the F answer (SJA1000-style, as Lawicel). */
#define MARV_SLCAN_STATUS_RX_FULL 0x01u   /**< receive queue full (frames lost towards host) */
#define MARV_SLCAN_STATUS_TX_FULL 0x02u   /**< transmit queue full (frames for the bus lost) */
#define MARV_SLCAN_STATUS_ERR_WARN 0x04u  /**< error warning */
#define MARV_SLCAN_STATUS_OVERRUN 0x08u   /**< data overrun */
#define MARV_SLCAN_STATUS_ERR_PASSIVE 0x20u
#define MARV_SLCAN_STATUS_ARB_LOST 0x40u
#define MARV_SLCAN_STATUS_BUS_ERROR 0x80u

/** Device options. */
#define MARV_SLCAN_DEV_ACK_FRAMES 0x01u /**< answer each accepted frame "z\r" ('t', 'r') or
                                             "Z\r" ('T', 'R'), as Lawicel's auto-poll mode */
#define MARV_SLCAN_DEV_START_OPEN 0x02u /**< channel open at init (for hosts that send no
                                             commands); needs bitrate_code >= 0 */

/** Code of a bit timing set with "sXXYY" (no S digit). */
#define MARV_SLCAN_BITRATE_BTR 9

typedef struct {
    uint8_t hw_version; /**< V answer digits 1-2 (hex) */
    uint8_t sw_version; /**< V answer digits 3-4 (hex) */
    char serial[5];     /**< N answer: 4 characters 0-9, A-Z, a-z, NUL-terminated */
    int bitrate_code;   /**< bit rate at init: -1 none (O needs an S first), 0..8 */
    uint32_t options;   /**< MARV_SLCAN_DEV_* */
} marv_slcan_device_config;

/** Channel states. */
#define MARV_SLCAN_CLOSED 0
#define MARV_SLCAN_OPEN 1
#define MARV_SLCAN_LISTEN 2

typedef struct {
    marv_slcan_device_config cfg;
    int state;                /**< MARV_SLCAN_CLOSED, _OPEN, _LISTEN */
    int bitrate_code;         /**< -1, 0..8, or MARV_SLCAN_BITRATE_BTR */
    uint8_t btr0;             /**< after "sXXYY" */
    uint8_t btr1;             /**< after "sXXYY" */
    int timestamps;           /**< Z1: frames towards the host carry a time stamp */
    uint8_t filter_mode;      /**< W, stored only */
    uint32_t acceptance_code; /**< M, stored only (default 0) */
    uint32_t acceptance_mask; /**< m, stored only (default 0xFFFFFFFF: all) */
    uint8_t status;           /**< pending MARV_SLCAN_STATUS_* bits, reported and cleared by F */
    uint32_t frames;          /**< frames accepted from the host */
    uint32_t commands;        /**< commands answered OK */
    uint32_t errors;          /**< lines answered with BEL */
} marv_slcan_device;

/** What a line was. */
#define MARV_SLCAN_EV_NONE 0    /**< empty line: nothing to do, no answer */
#define MARV_SLCAN_EV_FRAME 1   /**< a frame for the bus in ev->frame/flags; send ev->reply */
#define MARV_SLCAN_EV_COMMAND 2 /**< a command was carried out; send ev->reply */
#define MARV_SLCAN_EV_ERROR 3   /**< refused (ev->error says why); send ev->reply (BEL) */

/** Longest answer: "Vhhss\r" / "Fxx\r" / "Nssss\r" plus NUL. */
#define MARV_SLCAN_REPLY_MAX 8u

typedef struct {
    int kind;              /**< MARV_SLCAN_EV_* */
    int error;             /**< MARV_OK, or the MARV_SLCAN_E_* reason of an _ERROR */
    char command;          /**< first character of the line (0 for an empty line) */
    marv_can_frame frame;  /**< _FRAME */
    uint32_t flags;        /**< _FRAME: MARV_SLCAN_F_* */
    size_t skipped;        /**< _FRAME: garbage characters in front of the frame */
    char reply[MARV_SLCAN_REPLY_MAX]; /**< bytes to send back (NUL-terminated; may be empty) */
    size_t reply_len;
} marv_slcan_event;

/** Defaults: hw 0x10, sw 0x13 ("V1013"), serial "MARV", no bit rate, no options. */
int marv_slcan_device_default_config(marv_slcan_device_config *cfg);

/** Reset the device (closed unless START_OPEN, counters 0). cfg NULL: defaults.
 *  @return MARV_OK, MARV_E_NULL, MARV_SLCAN_E_SERIAL, _BITRATE or _OPTIONS. */
int marv_slcan_device_init(marv_slcan_device *d, const marv_slcan_device_config *cfg);

/**
 * Handle one received line (from marv_slcan_rx, terminator removed): carry out the command or
 * take the frame, and say what to answer (see the table above).
 * @return MARV_OK (ev filled) or MARV_E_NULL (d or ev NULL, or line NULL with len > 0).
 */
int marv_slcan_device_handle(marv_slcan_device *d, const char *line, size_t len,
                             marv_slcan_event *ev);

/**
 * Format a frame from the bus for the host: like marv_slcan_format, plus the time stamp
 * (now_ms modulo 60000, as Lawicel) when Z1 is on.
 * @param out_len receives the length (without the NUL)
 * @return MARV_OK, MARV_E_NULL, MARV_SLCAN_E_CLOSED (channel closed: frames are not forwarded),
 *         MARV_SLCAN_E_FRAME or MARV_SLCAN_E_BUFFER.
 */
int marv_slcan_device_format(const marv_slcan_device *d, const marv_can_frame *f,
                             uint32_t flags, uint32_t now_ms, char *buf, size_t n,
                             size_t *out_len);

/** OR status bits into the next F answer (e.g. a queue overflowed). MARV_OK or MARV_E_NULL. */
int marv_slcan_device_set_status(marv_slcan_device *d, uint8_t bits);

#endif /* MARV_SLCAN_H */
