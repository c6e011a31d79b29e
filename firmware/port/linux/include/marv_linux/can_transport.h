/**
 * @file can_transport.h
 * @brief Linux port: one small CAN transport interface over two back-ends,
 *        SocketCAN (CAN_RAW) and SLCAN (Lawicel ASCII over a tty or pty).
 *
 * Usage:
 *     marv_can_transport t;
 *     marv_can_options o;
 *     marv_can_default_options(&o);                 // filter = every marv frame
 *     if (marv_can_open(&t, "vcan0", &o) != 0)      // or "slcan:/dev/ttyUSB0"
 *         fprintf(stderr, "%s\n", marv_can_error(&t));
 *     marv_can_send(&t, &frame);
 *     r = marv_can_recv(&t, &msg, 100);             // 1 frame, 2 bus event, 0 timeout, <0 error
 *     marv_can_close(&t);
 *
 * Time stamps: msg.t_us is CLOCK_REALTIME in microseconds (marv_can_now_us() reads the same
 * clock). SocketCAN gives the kernel's receive time stamp (SO_TIMESTAMP, flag
 * MARV_CAN_F_TS_KERNEL); SLCAN stamps a frame when the read() that completed its line returned.
 *
 * SocketCAN: CAN_RAW socket, non-blocking, waited on with poll(); receive filters on the
 * configured identifiers (exact 11-bit match, data frames only); error frames enabled with a
 * subset of CAN_ERR_MASK (MARV_CAN_ERR_MASK_DEFAULT: no lost-arbitration reports) and decoded
 * into a readable status line; SO_RXQ_OVFL counts frames the kernel dropped for this socket;
 * every read/write must transfer exactly sizeof(struct can_frame) bytes; ENOBUFS (device queue
 * full) and EAGAIN on send are retried with an exponential back-off (100 us doubling to 5 ms)
 * for up to send_timeout_ms, then the frame is dropped and counted (MARV_CAN_E_NOBUFS); an
 * interface that is down (IFF_UP clear at open, ENETDOWN later) is reported as MARV_CAN_E_DOWN.
 * Without SocketCAN in the kernel (socket() fails with EAFNOSUPPORT) the error message is
 * MARV_CAN_NO_SOCKETCAN_MSG.
 *
 * SLCAN (Lawicel): the dialect (frame lines, line assembly, the adapter's answers) is the
 * core's, marv/marv_slcan.h, shared with the Cortex-M firmware: frames `t<iii><l><dd..>\r`,
 * `T<iiiiiiii><l><dd..>\r`, `r<iii><l>\r`, `R<iiiiiiii><l>\r` (hex digits in either case; an
 * optional 4-digit time-stamp suffix is accepted and ignored). The tty is put into raw mode
 * (cfmakeraw, CLOCAL|CREAD, baud from the options, VMIN 1, VTIME 0, O_NONBLOCK) and restored at
 * close. Robust parsing (marv_slcan_rx, marv_slcan_scan): a line that is not a valid frame is
 * retried from each later frame-start character (t, T, r, R) in it, so garbage in front of a
 * frame costs no frame; an over-long line is discarded up to its terminator, except from a
 * frame-start character on; BEL (0x07) is the adapter's error answer (counted in slcan_nak).
 * Host role (default): with a non-zero bitrate, "C\r", "S<n>\r", "O\r" are sent at open and
 * "C\r" at close (real adapters). Device role (slcan_device = 1): the transport answers the
 * adapter commands through marv_slcan_device (table in marv/marv_slcan.h) like an adapter
 * does, so that Linux's `slcand` (or `ldattach`) can attach the other end of the line to a
 * SocketCAN interface. Its channel starts closed with the bit rate preset to 500 kbit/s (S6,
 * so a bare "O" opens it): frames pass both ways only after the host's "O" (before that the
 * host's frames are answered with BEL, and marv_can_send returns MARV_CAN_E_DOWN).
 * Identifier filtering is done in software with the same list as SocketCAN.
 *
 * Error codes: -1300..-1399. Every failing call leaves a message in marv_can_error().
 */
#ifndef MARV_LINUX_CAN_TRANSPORT_H
#define MARV_LINUX_CAN_TRANSPORT_H

#include <stddef.h>
#include <stdint.h>
#include <termios.h>

#include "marv/marv_protocol.h"
#include "marv/marv_slcan.h"

#define MARV_CAN_E_PARAM (-1301)     /**< invalid argument (NULL, name too long, bad option) */
#define MARV_CAN_E_NOSUPPORT (-1302) /**< no SocketCAN (or no CAN_RAW) in this kernel */
#define MARV_CAN_E_NODEV (-1303)     /**< no such interface / serial device */
#define MARV_CAN_E_NOTCAN (-1304)    /**< the interface exists but is not a CAN interface */
#define MARV_CAN_E_DOWN (-1305)      /**< the interface is down */
#define MARV_CAN_E_IO (-1306)        /**< a system call failed (message says which and why) */
#define MARV_CAN_E_NOBUFS (-1307)    /**< transmit queue full for send_timeout_ms: frame dropped */
#define MARV_CAN_E_CLOSED (-1308)    /**< the serial line was hung up / end of file */
#define MARV_CAN_E_TIMEOUT (-1309)   /**< a serial write did not complete in send_timeout_ms */
#define MARV_CAN_E_PERM (-1310)      /**< permission denied */
#define MARV_CAN_E_NOTOPEN (-1311)   /**< transport not open */

/** The exact message of MARV_CAN_E_NOSUPPORT when the kernel has no CAN at all. */
#define MARV_CAN_NO_SOCKETCAN_MSG                                                              \
    "this kernel has no SocketCAN support (CONFIG_CAN): load the can, can-raw and vcan "      \
    "modules (modprobe vcan), or use SLCAN over a serial line"

/** Message flags. */
#define MARV_CAN_F_EXT MARV_SLCAN_F_EXT /**< 29-bit identifier (0x01) */
#define MARV_CAN_F_RTR MARV_SLCAN_F_RTR /**< remote request (0x02) */
#define MARV_CAN_F_ERR 0x04u       /**< bus event (error frame, adapter status): see status */
#define MARV_CAN_F_TS_KERNEL 0x08u /**< t_us is the kernel's receive time stamp */

/** Error classes requested by default: everything but lost arbitration (CAN_ERR_LOSTARB). */
#define MARV_CAN_ERR_MASK_DEFAULT 0x000001FDu

#define MARV_CAN_MAX_IDS 64u

typedef enum { MARV_CAN_NONE = 0, MARV_CAN_SOCKETCAN = 1, MARV_CAN_SLCAN = 2 } marv_can_kind;

/** A received frame with its time stamp. */
typedef struct {
    marv_can_frame frame; /**< id without flag bits; for an error frame the error class bits */
    uint32_t flags;       /**< MARV_CAN_F_* */
    int64_t t_us;         /**< receive time, CLOCK_REALTIME microseconds */
} marv_can_msg;

typedef struct {
    uint64_t tx_frames;          /**< frames sent completely */
    uint64_t tx_retries;         /**< ENOBUFS/EAGAIN/partial-write waits */
    uint64_t tx_dropped;         /**< frames given up after send_timeout_ms */
    uint64_t rx_frames;          /**< data frames delivered */
    uint64_t rx_filtered;        /**< frames dropped by the identifier filter (SLCAN) */
    uint64_t rx_error_frames;    /**< error frames / adapter status reports */
    uint64_t rx_malformed;       /**< wrong-size reads, invalid SLCAN lines */
    uint64_t rx_garbage_bytes;   /**< SLCAN bytes skipped while resynchronising */
    uint64_t rx_kernel_dropped;  /**< SO_RXQ_OVFL: frames the kernel dropped for this socket */
    uint64_t slcan_nak;          /**< BEL (error) answers received */
    uint64_t slcan_commands;     /**< adapter commands answered OK (device role) */
    uint64_t slcan_refused;      /**< lines answered with BEL (device role): malformed, unknown
                                      command, frame while the channel is closed */
} marv_can_stats;

typedef struct {
    const uint32_t *ids;   /**< receive filter: these 11-bit identifiers; NULL = all marv frames */
    size_t n_ids;          /**< entries of ids (<= MARV_CAN_MAX_IDS) */
    int accept_all;        /**< non-zero: no filter at all (a logger) */
    int recv_own;          /**< SocketCAN: also receive this socket's own frames */
    uint32_t err_mask;     /**< SocketCAN error classes; default MARV_CAN_ERR_MASK_DEFAULT */
    int send_timeout_ms;   /**< budget of one send (back-off, partial writes); default 20 */
    uint32_t bitrate;      /**< SLCAN host role: CAN bit rate for "S<n>" (0 = send no commands) */
    int slcan_device;      /**< SLCAN: answer adapter commands (device role, for slcand) */
    uint32_t baud;         /**< SLCAN tty baud rate, default 115200 (no effect on a pty) */
} marv_can_options;

/** Transport state (caller-owned; read it through the functions below). */
typedef struct {
    marv_can_kind kind;
    int fd;
    char name[64];
    uint32_t ids[MARV_CAN_MAX_IDS];
    size_t n_ids;
    int accept_all;
    int send_timeout_ms;
    int slcan_device;
    int slcan_close_on_exit;
    int have_termios;
    struct termios saved_termios;
    int bus_off, error_passive, error_warning; /**< SocketCAN bus state from error frames */
    marv_can_stats stats;
    char error[256];  /**< last error */
    char status[256]; /**< last bus event, decoded */
    /* SLCAN: line assembly and the adapter role (the core's marv_slcan) */
    marv_slcan_rx rx;
    marv_slcan_device dev;
    uint32_t rx_garbage_seen;  /**< rx.garbage_bytes already added to stats */
    uint32_t rx_overlong_seen; /**< rx.overlong already added to stats.rx_malformed */
    unsigned char rbuf[1024];
    size_t rpos, rlen;
    int64_t rbuf_t_us; /**< time the bytes in rbuf were read */
} marv_can_transport;

/** Fill the defaults listed in marv_can_options. */
void marv_can_default_options(marv_can_options *o);

/** Open a SocketCAN interface (o may be NULL for the defaults). */
int marv_can_open_socketcan(marv_can_transport *t, const char *ifname, const marv_can_options *o);
/** Open a serial device or pty slave for SLCAN. */
int marv_can_open_slcan(marv_can_transport *t, const char *path, const marv_can_options *o);
/** Use an already-open descriptor for SLCAN (e.g. a pty master); the transport owns it. */
int marv_can_open_slcan_fd(marv_can_transport *t, int fd, const char *name,
                           const marv_can_options *o);
/** Open by spec: "slcan:PATH" or a path starting with '/' -> SLCAN; "can:IF",
 *  "socketcan:IF" or a bare interface name -> SocketCAN. */
int marv_can_open(marv_can_transport *t, const char *spec, const marv_can_options *o);

/** Send one frame (DLC <= 8; id > 0x7FF is sent as an extended frame). 0 or a code. */
int marv_can_send(marv_can_transport *t, const marv_can_frame *f);
/**
 * Receive one frame, waiting at most timeout_ms (0 = poll, < 0 = forever).
 * @return 1: a data frame in *m; 2: a bus event in *m (MARV_CAN_F_ERR, text in
 *         marv_can_status()); 0: nothing (timeout or interrupted by a signal); < 0: error code.
 */
int marv_can_recv(marv_can_transport *t, marv_can_msg *m, int timeout_ms);
/**
 * The same, waiting at most until CLOCK_MONOTONIC reaches deadline_us (microseconds, the clock
 * of marv_can_mono_us(); MARV_CAN_FOREVER: no limit; a time already past: do not wait). For
 * absolute-time schedules: the wait ends at that microsecond (ppoll), not at a whole ms.
 */
int marv_can_recv_until(marv_can_transport *t, marv_can_msg *m, int64_t deadline_us);
/** CLOCK_MONOTONIC in microseconds: the clock of marv_can_recv_until's deadlines. */
int64_t marv_can_mono_us(void);
#define MARV_CAN_FOREVER INT64_MAX
/** 1 when the link is usable (SocketCAN: IFF_UP; SLCAN: open), 0 when down, < 0 on error. */
int marv_can_link_up(marv_can_transport *t);
/** The descriptor to poll() on (-1 when closed). Note SLCAN may hold buffered frames. */
int marv_can_fd(const marv_can_transport *t);
const char *marv_can_error(const marv_can_transport *t);
const char *marv_can_status(const marv_can_transport *t);
const marv_can_stats *marv_can_get_stats(const marv_can_transport *t);
/** Close (SLCAN host with a bitrate: send "C\r" first; restore the tty). Safe to repeat. */
void marv_can_close(marv_can_transport *t);

/** Name of an error code. */
const char *marv_can_strerror(int code);
/** CLOCK_REALTIME in microseconds (the clock of the receive time stamps). */
int64_t marv_can_now_us(void);

/** Decode a SocketCAN error frame (id with CAN_ERR_FLAG stripped, data as received) into
 *  readable text; returns the length written (truncated to n-1). */
size_t marv_can_describe_error(uint32_t err_class, const uint8_t data[8], char *buf, size_t n);

/* marv_slcan_format(), marv_slcan_parse() and marv_slcan_bitrate_code() (formerly declared
 * here) are the core's now: marv/marv_slcan.h, included above. */

/**
 * Create a pseudo-terminal pair for SLCAN: *master and *slave are open (O_NONBLOCK,
 * close-on-exec), the slave in raw mode; slave_path receives its name (e.g. /dev/pts/3).
 * @return 0 or MARV_CAN_E_IO (err, if not NULL, gets the message).
 */
int marv_slcan_openpty(int *master, int *slave, char *slave_path, size_t n, char *err,
                       size_t errlen);

#endif /* MARV_LINUX_CAN_TRANSPORT_H */
