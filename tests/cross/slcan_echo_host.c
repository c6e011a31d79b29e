/* Host side of ctest cross.cortex_m4_slcan_echo / cross.cortex_m0_slcan_echo: the project's Linux
 * SLCAN transport (firmware/port/linux, host role) talks to the Cortex-M image marv_slcan_echo
 * running under qemu-system-arm, whose UART0 is a host pseudo-terminal (-serial pty).
 *
 *   slcan_echo_host [--frames N] [--label TEXT] -- QEMU-COMMAND [ARG...]
 *
 * 1. Starts QEMU-COMMAND (qemu must be the process itself, e.g. `sh run_qemu_slcan_echo.sh`
 *    which execs it) with stdout+stderr on a pipe, and reads qemu's line
 *    "char device redirected to /dev/pts/N (label serial0)".
 * 2. Opens that pty with marv_can_open_slcan() and a bit rate, so the transport sends
 *    "C\r", "S6\r", "O\r" like for a USB adapter. Warm-up: one frame is sent (again every
 *    300 ms) until its answer comes: qemu only notices that the pty was opened on its 1 s
 *    reconnect poll (chardev/char-pty.c) and drops what the guest sends before that.
 * 3. Sends N frames (default 200; mixed standard/extended ids, DLC 0..8, edge ids 0x000,
 *    0x7FF, 0x1FFFFFFF): the first half spaced (one at a time, waiting for the answer, then a
 *    pause of 1-4 ms, so the device sleeps in WFI between frames), the second half back to
 *    back (all sent as fast as the transport writes, answers collected as they come). Every
 *    answer must be the frame with id + 1 (modulo the id width, same format) and every data
 *    byte inverted, in order, none missing, none extra, no BEL, no malformed line.
 * 4. Sends a broken frame line ("t12\r": the device must answer BEL) and "F\r" (the status
 *    must be 00: no byte lost in the device's UART rings or overruns).
 * 5. Prints the round-trip latency (median, max) of the spaced frames, the burst's latency and
 *    throughput (frames/s, bytes/s each way) and ends qemu.
 *
 * About the figures: qemu's UART models (hw/char/cmsdk-apb-uart.c, hw/char/nrf51_uart.c) have
 * no baud timing. BAUDDIV/BAUDRATE are programmed for 115200 baud but not enforced: a byte
 * moves as soon as the guest writes/reads the data register and the pty has room. So the
 * numbers measure the emulator, the pty and the firmware's interrupt path, not a 115200-baud
 * line (where one 22-character frame line alone takes 22 * 10 / 115200 = 1.9 ms).
 * Exit status: 0 pass, 1 a check failed, 2 usage or set-up error.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "marv_linux/can_transport.h"

#define MAX_FRAMES 2000
#define QEMU_START_TIMEOUT_MS 10000
#define ANSWER_TIMEOUT_MS 2000

static pid_t g_qemu = -1;
static char g_log[8192];
static size_t g_log_len;
static int g_out_fd = -1;

static void msleep(long ms)
{
    struct timespec ts = {ms / 1000, (ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

/* Read what qemu printed (non-blocking) into the log. */
static void drain_qemu_output(void)
{
    for (;;) {
        ssize_t n;
        if (g_out_fd < 0 || g_log_len + 1u >= sizeof g_log) {
            return;
        }
        n = read(g_out_fd, g_log + g_log_len, sizeof g_log - 1u - g_log_len);
        if (n <= 0) {
            return;
        }
        g_log_len += (size_t)n;
        g_log[g_log_len] = '\0';
    }
}

static void stop_qemu(void)
{
    if (g_qemu > 0) {
        int st;
        kill(g_qemu, SIGTERM);
        waitpid(g_qemu, &st, 0);
        g_qemu = -1;
    }
    drain_qemu_output();
}

/* Start argv with stdout/stderr on a pipe; wait for the pty line; path into pts. */
static int start_qemu(char **argv, char *pts, size_t n)
{
    int p[2];
    long waited = 0;
    if (pipe(p) != 0) {
        perror("pipe");
        return -1;
    }
    g_qemu = fork();
    if (g_qemu < 0) {
        perror("fork");
        return -1;
    }
    if (g_qemu == 0) {
        prctl(PR_SET_PDEATHSIG, SIGTERM); /* qemu goes when this program goes */
        dup2(p[1], STDOUT_FILENO);
        dup2(p[1], STDERR_FILENO);
        close(p[0]);
        close(p[1]);
        execvp(argv[0], argv);
        _exit(127);
    }
    close(p[1]);
    g_out_fd = p[0];
    (void)fcntl(g_out_fd, F_SETFL, fcntl(g_out_fd, F_GETFL) | O_NONBLOCK);
    while (waited < QEMU_START_TIMEOUT_MS) {
        const char *at;
        drain_qemu_output();
        at = strstr(g_log, "char device redirected to ");
        if (at != NULL) {
            const char *path = at + strlen("char device redirected to ");
            size_t k = 0u;
            while (path[k] != '\0' && path[k] != ' ' && path[k] != '\n' && k + 1u < n) {
                pts[k] = path[k];
                ++k;
            }
            pts[k] = '\0';
            if (path[k] == ' ' || path[k] == '\n') {
                return 0;
            }
        }
        if (waitpid(g_qemu, NULL, WNOHANG) == g_qemu) {
            g_qemu = -1;
            fprintf(stderr, "qemu ended before opening its pty:\n%s\n", g_log);
            return -1;
        }
        msleep(10);
        waited += 10;
    }
    fprintf(stderr, "no 'char device redirected to' line from qemu within %d ms:\n%s\n",
            QEMU_START_TIMEOUT_MS, g_log);
    return -1;
}

/* Frame i of the run and the answer expected for it. */
static void make_frame(int i, marv_can_frame *f, marv_can_frame *answer, uint32_t *aflags)
{
    const int ext = (i % 5 == 3) || i == 2;
    uint32_t k;
    memset(f, 0, sizeof *f);
    if (i == 0) {
        f->id = 0x000u;
    } else if (i == 1) {
        f->id = 0x7FFu; /* + 1 wraps to 0x000 (11-bit) */
    } else if (i == 2) {
        f->id = 0x1FFFFFFFu; /* + 1 wraps to 0 (29-bit) */
    } else if (ext) {
        f->id = 0x800u + ((uint32_t)i * 0x01234567u) % 0x1FFFF000u; /* > 0x7FF: extended */
    } else {
        f->id = ((uint32_t)i * 37u + 0x100u) & 0x7FFu;
    }
    f->len = (uint8_t)(i % 9);
    for (k = 0u; k < f->len; ++k) {
        f->data[k] = (uint8_t)((uint32_t)i + 31u * k);
    }
    memset(answer, 0, sizeof *answer);
    answer->id = (f->id + 1u) & (ext ? 0x1FFFFFFFu : 0x7FFu);
    answer->len = f->len;
    for (k = 0u; k < f->len; ++k) {
        answer->data[k] = (uint8_t)~f->data[k];
    }
    *aflags = ext ? MARV_CAN_F_EXT : 0u;
}

/* Characters of the frame line the transport writes for f (with '\r'). */
static size_t line_chars(const marv_can_frame *f, int ext)
{
    return 1u + (ext ? 8u : 3u) + 1u + 2u * f->len + 1u;
}

static int cmp_i64(const void *a, const void *b)
{
    const int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return (x > y) - (x < y);
}

static void stats_ms(int64_t *v, int n, double *median, double *max)
{
    qsort(v, (size_t)n, sizeof v[0], cmp_i64);
    *median = n == 0 ? 0.0
                     : (n % 2 ? (double)v[n / 2] : 0.5 * (double)(v[n / 2 - 1] + v[n / 2])) /
                           1000.0;
    *max = n == 0 ? 0.0 : (double)v[n - 1] / 1000.0;
}

static int failures;

#define CHECK(cond, ...)                                                                         \
    do {                                                                                         \
        if (!(cond)) {                                                                           \
            failures++;                                                                          \
            fprintf(stderr, "FAIL: " __VA_ARGS__);                                               \
            fputc('\n', stderr);                                                                 \
        }                                                                                        \
    } while (0)

/* One received message against the expected answer of frame i. 1 = right. */
static int answer_ok(const marv_can_msg *m, int i)
{
    marv_can_frame f, a;
    uint32_t af;
    make_frame(i, &f, &a, &af);
    if (m->frame.id != a.id || m->frame.len != a.len || m->flags != af ||
        memcmp(m->frame.data, a.data, 8u) != 0) {
        fprintf(stderr,
                "FAIL: answer %d: got id 0x%X len %u flags 0x%X data %02X %02X..., expected "
                "id 0x%X len %u flags 0x%X data %02X %02X...\n",
                i, (unsigned)m->frame.id, (unsigned)m->frame.len, (unsigned)m->flags,
                m->frame.data[0], m->frame.data[1], (unsigned)a.id, (unsigned)a.len,
                (unsigned)af, a.data[0], a.data[1]);
        return 0;
    }
    return 1;
}

static int raw_write(marv_can_transport *t, const char *s)
{
    const size_t n = strlen(s);
    return write(marv_can_fd(t), s, n) == (ssize_t)n ? 0 : -1;
}

int main(int argc, char **argv)
{
    int n_frames = 200, i, a, rc, warm = 0, next = 0;
    const char *label = "";
    char pts[256];
    marv_can_transport t;
    marv_can_options o;
    marv_can_msg m;
    static int64_t t_sent[MAX_FRAMES], rtt[MAX_FRAMES];
    int64_t t0, t_burst0 = 0, t_burst1 = 0;
    size_t up_bytes = 0u, down_bytes = 0u;
    double med, mx, bmed, bmx;
    int spaced;

    for (a = 1; a < argc; ++a) {
        if (strcmp(argv[a], "--frames") == 0 && a + 1 < argc) {
            n_frames = atoi(argv[++a]);
        } else if (strcmp(argv[a], "--label") == 0 && a + 1 < argc) {
            label = argv[++a];
        } else if (strcmp(argv[a], "--") == 0) {
            ++a;
            break;
        } else {
            break;
        }
    }
    if (a >= argc || n_frames < 2 || n_frames > MAX_FRAMES) {
        fprintf(stderr, "usage: %s [--frames 2..%d] [--label TEXT] -- QEMU-COMMAND [ARG...]\n",
                argv[0], MAX_FRAMES);
        return 2;
    }
    spaced = n_frames / 2;
    signal(SIGPIPE, SIG_IGN);
    if (start_qemu(argv + a, pts, sizeof pts) != 0) {
        stop_qemu();
        return 2;
    }
    printf("qemu UART0 on %s\n", pts);

    marv_can_default_options(&o);
    o.accept_all = 1;
    o.bitrate = 500000u; /* "C\r", "S6\r", "O\r" at open, "C\r" at close */
    o.send_timeout_ms = 2000;
    rc = marv_can_open_slcan(&t, pts, &o);
    if (rc != 0) {
        fprintf(stderr, "open %s: %s\n", pts, marv_can_error(&t));
        stop_qemu();
        return 2;
    }

    /* warm-up: until qemu has noticed the connection and the device answers */
    t0 = marv_can_mono_us();
    {
        marv_can_frame f;
        memset(&f, 0, sizeof f);
        f.id = 0x7E0u;
        f.len = 1u;
        f.data[0] = 0x5Au;
        for (warm = 0; warm < 30; ++warm) {
            int got = 0;
            (void)marv_can_send(&t, &f);
            while ((rc = marv_can_recv(&t, &m, 300)) > 0) {
                if (rc == 1 && m.frame.id == 0x7E1u && m.frame.data[0] == 0xA5u) {
                    got = 1;
                    break;
                }
            }
            if (got) {
                break;
            }
        }
        if (warm == 30) {
            fprintf(stderr, "no answer to the warm-up frame in 9 s\n");
            drain_qemu_output();
            fprintf(stderr, "%s\n", g_log);
            stop_qemu();
            return 2;
        }
        while (marv_can_recv(&t, &m, 200) > 0) {
            /* answers of repeated warm-up frames */
        }
    }
    printf("device answered after %.0f ms (%d warm-up frame(s))\n",
           (double)(marv_can_mono_us() - t0) / 1000.0, warm + 1);
    {
        const marv_can_stats *s = marv_can_get_stats(&t);
        CHECK(s->slcan_nak == 0u, "BEL answer during the set-up (C, S6, O)");
    }

    /* spaced: one at a time */
    for (i = 0; i < spaced; ++i) {
        marv_can_frame f, ans;
        uint32_t af;
        make_frame(i, &f, &ans, &af);
        t_sent[i] = marv_can_mono_us();
        rc = marv_can_send(&t, &f);
        CHECK(rc == 0, "send %d: %s", i, marv_can_error(&t));
        up_bytes += line_chars(&f, af != 0u);
        rc = marv_can_recv(&t, &m, ANSWER_TIMEOUT_MS);
        rtt[i] = marv_can_mono_us() - t_sent[i];
        CHECK(rc == 1, "answer %d: recv returned %d (%s)", i, rc,
              rc == 2 ? marv_can_status(&t) : marv_can_error(&t));
        if (rc == 1) {
            CHECK(answer_ok(&m, i), "answer %d wrong", i);
            down_bytes += 2u + line_chars(&ans, af != 0u); /* "z\r" + the answer */
        }
        next = i + 1;
        msleep(1 + i % 4);
    }

    /* back to back: send everything, collect answers as they come */
    t_burst0 = marv_can_mono_us();
    for (i = spaced; i < n_frames; ++i) {
        marv_can_frame f, ans;
        uint32_t af;
        make_frame(i, &f, &ans, &af);
        t_sent[i] = marv_can_mono_us();
        rc = marv_can_send(&t, &f);
        CHECK(rc == 0, "send %d: %s", i, marv_can_error(&t));
        up_bytes += line_chars(&f, af != 0u);
        while (next <= i && (rc = marv_can_recv(&t, &m, 0)) > 0) {
            CHECK(rc == 1, "burst: unexpected event: %s", marv_can_status(&t));
            if (rc == 1) {
                rtt[next] = marv_can_mono_us() - t_sent[next];
                CHECK(answer_ok(&m, next), "answer %d wrong", next);
                make_frame(next, &f, &ans, &af);
                down_bytes += 2u + line_chars(&ans, af != 0u);
                next++;
            }
        }
    }
    while (next < n_frames) {
        marv_can_frame f, ans;
        uint32_t af;
        rc = marv_can_recv(&t, &m, ANSWER_TIMEOUT_MS);
        if (rc <= 0) {
            CHECK(0, "burst: answers %d..%d missing (recv %d: %s)", next, n_frames - 1, rc,
                  rc < 0 ? marv_can_error(&t) : "timeout");
            break;
        }
        CHECK(rc == 1, "burst: unexpected event: %s", marv_can_status(&t));
        if (rc == 1) {
            rtt[next] = marv_can_mono_us() - t_sent[next];
            CHECK(answer_ok(&m, next), "answer %d wrong", next);
            make_frame(next, &f, &ans, &af);
            down_bytes += 2u + line_chars(&ans, af != 0u);
            next++;
        }
    }
    t_burst1 = marv_can_mono_us();
    rc = marv_can_recv(&t, &m, 100);
    CHECK(rc == 0, "an extra message after the last answer (recv %d, id 0x%X)", rc,
          (unsigned)m.frame.id);

    /* the device's error answer and its status */
    CHECK(raw_write(&t, "t12\r") == 0, "raw write");
    rc = marv_can_recv(&t, &m, 1000);
    CHECK(rc == 2 && strstr(marv_can_status(&t), "BEL") != NULL,
          "broken line 't12': expected the BEL answer, recv %d", rc);
    CHECK(raw_write(&t, "F\r") == 0, "raw write");
    rc = marv_can_recv(&t, &m, 1000);
    CHECK(rc == 2 && (m.flags & MARV_CAN_F_ERR) != 0u && m.frame.data[0] == 0u,
          "status: expected F00 (nothing lost in the device), recv %d, status '%s'", rc,
          marv_can_status(&t));
    {
        const marv_can_stats *s = marv_can_get_stats(&t);
        CHECK(s->rx_malformed == 0u, "%llu malformed lines from the device",
              (unsigned long long)s->rx_malformed);
        CHECK(s->slcan_nak == 1u, "%llu BEL answers, expected 1 (for 't12')",
              (unsigned long long)s->slcan_nak);
        CHECK(s->tx_dropped == 0u, "frames dropped on send");
        printf("host transport: tx_frames %llu, rx_frames %llu, rx_malformed %llu, "
               "tx_retries %llu\n",
               (unsigned long long)s->tx_frames, (unsigned long long)s->rx_frames,
               (unsigned long long)s->rx_malformed, (unsigned long long)s->tx_retries);
    }
    marv_can_close(&t);

    stats_ms(rtt, spaced, &med, &mx);
    stats_ms(rtt + spaced, n_frames - spaced, &bmed, &bmx);
    {
        const double secs = (double)(t_burst1 - t_burst0) / 1e6;
        const int nb = n_frames - spaced;
        size_t bu = 0u, bd = 0u;
        for (i = spaced; i < n_frames; ++i) {
            marv_can_frame f, ans;
            uint32_t af;
            make_frame(i, &f, &ans, &af);
            bu += line_chars(&f, af != 0u);
            bd += 2u + line_chars(&ans, af != 0u);
        }
        printf("slcan echo %s: %d frames, %d answers right and in order, %d failure(s)\n",
               label, n_frames, next, failures);
        printf("  spaced (%d, one at a time, 1-4 ms apart): round trip median %.3f ms, max %.3f "
               "ms\n",
               spaced, med, mx);
        printf("  back to back (%d): %.1f ms for all, %.0f frames/s, %.0f B/s to the device, "
               "%.0f B/s back; round trip median %.3f ms, max %.3f ms\n",
               nb, secs * 1e3, secs > 0.0 ? nb / secs : 0.0, secs > 0.0 ? bu / secs : 0.0,
               secs > 0.0 ? bd / secs : 0.0, bmed, bmx);
        printf("  bytes in total: %zu to the device, %zu back (frames and z acknowledgements)\n",
               up_bytes, down_bytes);
        printf("  note: qemu's UART models have no baud timing (115200 programmed, not "
               "enforced);\n        at a real 115200 baud, %d back-to-back frames would take "
               "at least %.0f ms\n",
               nb, (double)(bd > bu ? bd : bu) * 10.0 / 115200.0 * 1e3);
    }
    stop_qemu();
    printf("qemu output:\n%s", g_log);
    return failures == 0 ? 0 : 1;
}
