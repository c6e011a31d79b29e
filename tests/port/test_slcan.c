/* Tests of the SLCAN transport over a pseudo-terminal pair (no CAN in the kernel needed):
 * line format and parser against hand-written Lawicel lines, frames round trip in both
 * directions with time stamps, software filter, resynchronisation on garbage (prefix garbage,
 * over-long lines, BEL, junk lines), incoming lines split across reads, outgoing partial writes
 * under back-pressure, write timeout with drop count, the adapter (device) role answering
 * slcand's commands, adapter status, hang-up, and the transport's common error paths. */
#define _GNU_SOURCE
#include <check.h>
#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "marv_linux/can_transport.h"

static void msleep(long ms)
{
    struct timespec ts = {ms / 1000, (ms % 1000) * 1000000L};
    nanosleep(&ts, NULL);
}

/* Write all bytes to a raw descriptor (test side). */
static void raw_write(int fd, const char *s, size_t n)
{
    size_t off = 0u;
    while (off < n) {
        const ssize_t w = write(fd, s + off, n - off);
        if (w > 0) {
            off += (size_t)w;
        } else if (w < 0 && (errno == EAGAIN || errno == EINTR)) {
            msleep(1);
        } else {
            ck_abort_msg("raw write failed: %s", strerror(errno));
        }
    }
}

/* Read what is available within ms milliseconds (test side). */
static size_t raw_read(int fd, char *buf, size_t n, long ms)
{
    size_t got = 0u;
    long waited = 0;
    while (got < n - 1u && waited <= ms) {
        const ssize_t r = read(fd, buf + got, n - 1u - got);
        if (r > 0) {
            got += (size_t)r;
        } else {
            msleep(2);
            waited += 2;
        }
    }
    buf[got] = '\0';
    return got;
}

/* A pty pair: *a = transport on the slave (by path), *b = transport on the master fd. */
static void pty_pair(marv_can_transport *a, const marv_can_options *oa, marv_can_transport *b,
                     const marv_can_options *ob, int *master_out)
{
    int m, s;
    char path[128], err[256];
    ck_assert_int_eq(marv_slcan_openpty(&m, &s, path, sizeof path, err, sizeof err), 0);
    ck_assert_int_eq(marv_can_open_slcan(a, path, oa), 0);
    close(s);
    if (b != NULL) {
        ck_assert_int_eq(marv_can_open_slcan_fd(b, m, "pty-master", ob), 0);
    }
    if (master_out != NULL) {
        *master_out = m;
    }
}

static marv_can_options accept_all(void)
{
    marv_can_options o;
    marv_can_default_options(&o);
    o.accept_all = 1;
    return o;
}

/* ------------------------------------------------------------------ format / parse */
START_TEST(test_format_lines)
{
    char buf[40];
    marv_can_frame f;
    const marv_msg_wheel_cmd c = {1000, -1000, 1u, 5u};
    ck_assert_int_eq(marv_proto_pack_wheel_cmd(&c, &f), MARV_OK);
    ck_assert_uint_eq(marv_slcan_format(&f, 0u, buf, sizeof buf), 22u);
    ck_assert_str_eq(buf, "t1008E80318FC010050C5\r"); /* as test_golden_wheel_cmd */
    memset(&f, 0, sizeof f);
    f.id = 0x010u;
    f.len = 1u;
    f.data[0] = 1u;
    marv_slcan_format(&f, 0u, buf, sizeof buf);
    ck_assert_str_eq(buf, "t010101\r");
    f.id = 0x12345678u; /* > 0x7FF: extended */
    f.len = 2u;
    f.data[0] = 0xAB;
    f.data[1] = 0x0C;
    marv_slcan_format(&f, 0u, buf, sizeof buf);
    ck_assert_str_eq(buf, "T123456782AB0C\r");
    f.id = 0x7FFu;
    f.len = 0u;
    marv_slcan_format(&f, 0u, buf, sizeof buf);
    ck_assert_str_eq(buf, "t7FF0\r");
    f.len = 3u;
    marv_slcan_format(&f, MARV_CAN_F_RTR, buf, sizeof buf);
    ck_assert_str_eq(buf, "r7FF3\r");
    /* buffer too small, DLC > 8 */
    ck_assert_uint_eq(marv_slcan_format(&f, 0u, buf, 5u), 0u);
    f.len = 9u;
    ck_assert_uint_eq(marv_slcan_format(&f, 0u, buf, sizeof buf), 0u);
}
END_TEST

START_TEST(test_parse_lines)
{
    marv_can_frame f;
    uint32_t fl;
#define P(s) marv_slcan_parse(s, strlen(s), &f, &fl)
    ck_assert_int_eq(P("t1008E80318FC010050C5"), 1);
    ck_assert_uint_eq(f.id, 0x100u);
    ck_assert_uint_eq(f.len, 8u);
    ck_assert_uint_eq(f.data[0], 0xE8u);
    ck_assert_uint_eq(f.data[7], 0xC5u);
    ck_assert_uint_eq(fl, 0u);
    ck_assert_int_eq(P("t1a02bbcc"), 1); /* lower-case hex */
    ck_assert_uint_eq(f.id, 0x1A0u);
    ck_assert_uint_eq(f.data[1], 0xCCu);
    ck_assert_int_eq(P("t1a02bbcc1234"), 1); /* time-stamp suffix */
    ck_assert_uint_eq(f.len, 2u);
    ck_assert_int_eq(P("t0000"), 1);
    ck_assert_uint_eq(f.len, 0u);
    ck_assert_int_eq(P("T1FFFFFFF1AA"), 1);
    ck_assert_uint_eq(f.id, 0x1FFFFFFFu);
    ck_assert_uint_eq(fl, MARV_CAN_F_EXT);
    ck_assert_int_eq(P("r1238"), 1);
    ck_assert_uint_eq(fl, MARV_CAN_F_RTR);
    ck_assert_uint_eq(f.len, 8u);
    ck_assert_int_eq(P("R000000010"), 1);
    ck_assert_uint_eq(fl, MARV_CAN_F_EXT | MARV_CAN_F_RTR);
    /* invalid */
    ck_assert_int_eq(P(""), 0);
    ck_assert_int_eq(P("t"), 0);
    ck_assert_int_eq(P("t100"), 0);           /* no DLC */
    ck_assert_int_eq(P("t1009AABBCCDDEEFF0011"), 0); /* DLC 9 */
    ck_assert_int_eq(P("t8001AA"), 0);        /* 11-bit id > 0x7FF */
    ck_assert_int_eq(P("T200000001AA"), 0);   /* 29-bit id > 0x1FFFFFFF */
    ck_assert_int_eq(P("t1002AAB"), 0);       /* short data */
    ck_assert_int_eq(P("t1002AABBC"), 0);     /* one digit too many */
    ck_assert_int_eq(P("t1002AAXB"), 0);      /* non-hex data */
    ck_assert_int_eq(P("tG002AABB"), 0);      /* non-hex id */
    ck_assert_int_eq(P("t1002AABB12G4"), 0);  /* non-hex time stamp */
    ck_assert_int_eq(P("x1002AABB"), 0);
    ck_assert_int_eq(P("r1239"), 0);
#undef P
    ck_assert_int_eq(marv_slcan_bitrate_code(500000u), 6);
    ck_assert_int_eq(marv_slcan_bitrate_code(1000000u), 8);
    ck_assert_int_eq(marv_slcan_bitrate_code(10000u), 0);
    ck_assert_int_eq(marv_slcan_bitrate_code(33333u), -1);
}
END_TEST

/* ------------------------------------------------------------------ round trips */
START_TEST(test_roundtrip_all_frames)
{
    marv_can_transport a, b;
    marv_can_frame fr[9];
    marv_can_msg m;
    int i, n = 0;
    int64_t t0, t1;
    {
        const marv_msg_stop s = {1u};
        const marv_msg_wheel_cmd c = {-750, 750, 1u, 3u};
        const marv_msg_wheel_odom o = {0xFFFFFEu, 12u, 1u, 0u, 0u, 0u, 4u};
        const marv_msg_hitch h = {{1u, 4095u, 2048u, 0u}, 3u, 5u};
        const marv_msg_ctrl_status1 s1 = {0u, -12, 500, 1u, 6u};
        const marv_msg_ctrl_status2 s2 = {300, 800, 4000, 4000, 7u};
        const marv_msg_heartbeat h1 = {1u, 1u, 123456u, 8u};
        const marv_msg_heartbeat h2 = {2u, 2u, 7u, 9u};
        const marv_msg_heartbeat h3 = {3u, 3u, 0xFFFFFFFFu, 10u};
        marv_proto_pack_stop(&s, &fr[n++]);
        marv_proto_pack_wheel_cmd(&c, &fr[n++]);
        marv_proto_pack_wheel_odom(&o, &fr[n++]);
        marv_proto_pack_hitch(&h, &fr[n++]);
        marv_proto_pack_ctrl_status1(&s1, &fr[n++]);
        marv_proto_pack_ctrl_status2(&s2, &fr[n++]);
        marv_proto_pack_heartbeat(&h1, &fr[n++]);
        marv_proto_pack_heartbeat(&h2, &fr[n++]);
        marv_proto_pack_heartbeat(&h3, &fr[n++]);
    }
    pty_pair(&a, NULL, &b, NULL, NULL);
    /* a -> b */
    t0 = marv_can_now_us();
    for (i = 0; i < n; ++i) {
        ck_assert_int_eq(marv_can_send(&a, &fr[i]), 0);
    }
    for (i = 0; i < n; ++i) {
        ck_assert_int_eq(marv_can_recv(&b, &m, 1000), 1);
        ck_assert_uint_eq(m.frame.id, fr[i].id);
        ck_assert_uint_eq(m.frame.len, fr[i].len);
        ck_assert_mem_eq(m.frame.data, fr[i].data, fr[i].len);
        ck_assert_uint_eq(m.flags, 0u);
    }
    t1 = marv_can_now_us();
    ck_assert(m.t_us >= t0 && m.t_us <= t1);
    /* b -> a */
    for (i = n - 1; i >= 0; --i) {
        ck_assert_int_eq(marv_can_send(&b, &fr[i]), 0);
    }
    for (i = n - 1; i >= 0; --i) {
        marv_msg_wheel_cmd c;
        ck_assert_int_eq(marv_can_recv(&a, &m, 1000), 1);
        ck_assert_uint_eq(m.frame.id, fr[i].id);
        ck_assert_mem_eq(m.frame.data, fr[i].data, fr[i].len);
        if (m.frame.id == MARV_PROTO_ID_WHEEL_CMD) {
            ck_assert_int_eq(marv_proto_unpack_wheel_cmd(&m.frame, &c), MARV_OK);
            ck_assert_int_eq(c.left_mm_s, -750);
        }
    }
    /* nothing more: a timeout returns 0 after about the timeout */
    t0 = marv_can_now_us();
    ck_assert_int_eq(marv_can_recv(&a, &m, 50), 0);
    t1 = marv_can_now_us();
    ck_assert_int_ge(t1 - t0, 45000);
    ck_assert_int_eq(marv_can_recv(&a, &m, 0), 0);
    ck_assert_uint_eq(marv_can_get_stats(&a)->tx_frames, (uint64_t)n);
    ck_assert_uint_eq(marv_can_get_stats(&a)->rx_frames, (uint64_t)n);
    ck_assert_uint_eq(marv_can_get_stats(&b)->rx_malformed, 0u);
    ck_assert_int_eq(marv_can_link_up(&a), 1);
    marv_can_close(&a);
    marv_can_close(&b);
    marv_can_close(&b); /* repeated close is harmless */
    ck_assert_int_eq(marv_can_link_up(&a), 0);
}
END_TEST

START_TEST(test_software_filter)
{
    marv_can_transport a, b;
    marv_can_options ob;
    marv_can_msg m;
    marv_can_frame f;
    const uint32_t ids[] = {MARV_PROTO_ID_WHEEL_CMD, MARV_PROTO_ID_STOP};
    marv_can_default_options(&ob);
    ob.ids = ids;
    ob.n_ids = 2u;
    pty_pair(&a, NULL, &b, &ob, NULL);
    memset(&f, 0, sizeof f);
    f.len = 1u;
    f.id = MARV_PROTO_ID_HITCH;
    ck_assert_int_eq(marv_can_send(&a, &f), 0);
    f.id = 0x555u;
    ck_assert_int_eq(marv_can_send(&a, &f), 0);
    f.id = MARV_PROTO_ID_STOP;
    ck_assert_int_eq(marv_can_send(&a, &f), 0);
    /* extended and RTR frames with a wanted identifier never pass a marv filter */
    raw_write(marv_can_fd(&a), "T000001001AA\rr1001\r", 19u);
    f.id = MARV_PROTO_ID_WHEEL_CMD;
    ck_assert_int_eq(marv_can_send(&a, &f), 0);
    ck_assert_int_eq(marv_can_recv(&b, &m, 500), 1);
    ck_assert_uint_eq(m.frame.id, MARV_PROTO_ID_STOP);
    ck_assert_int_eq(marv_can_recv(&b, &m, 500), 1);
    ck_assert_uint_eq(m.frame.id, MARV_PROTO_ID_WHEEL_CMD);
    ck_assert_uint_eq(m.flags, 0u);
    ck_assert_int_eq(marv_can_recv(&b, &m, 20), 0);
    ck_assert_uint_eq(marv_can_get_stats(&b)->rx_filtered, 4u);
    marv_can_close(&a);
    marv_can_close(&b);
}
END_TEST

/* ------------------------------------------------------------------ resynchronisation */
START_TEST(test_garbage_resync)
{
    marv_can_transport a;
    marv_can_msg m;
    const marv_can_options o = accept_all();
    int master, i;
    char longjunk[200];
    const char junk1[] = "xx\x01\xff" "zz" "t1002AABB\r"; /* garbage glued to a frame */
    const char junk2[] = "hello world\r"                   /* a junk line */
                         "t12\r"                           /* a broken frame */
                         "t100\a"                          /* cut by BEL */
                         "t2001FF\n";                      /* '\n' also ends a line */
    pty_pair(&a, &o, NULL, NULL, &master);
    raw_write(master, junk1, sizeof junk1 - 1u);
    raw_write(master, junk2, sizeof junk2 - 1u);
    for (i = 0; i < 150; ++i) {
        longjunk[i] = (char)('0' + i % 10); /* an over-long line without frame start */
    }
    memcpy(longjunk + 150, "t4001AA\r\r", 9u); /* ...then a frame; an empty line */
    raw_write(master, longjunk, 159u);
    raw_write(master, "T123456782AB0C\rt3000\r", 21u);

    ck_assert_int_eq(marv_can_recv(&a, &m, 1000), 1);
    ck_assert_uint_eq(m.frame.id, 0x100u);
    ck_assert_uint_eq(m.frame.len, 2u);
    ck_assert_uint_eq(m.frame.data[0], 0xAAu);
    ck_assert_uint_eq(m.frame.data[1], 0xBBu);
    ck_assert_int_eq(marv_can_recv(&a, &m, 1000), 2); /* the BEL */
    ck_assert_uint_eq(m.flags, MARV_CAN_F_ERR);
    ck_assert_ptr_nonnull(strstr(marv_can_status(&a), "BEL"));
    ck_assert_int_eq(marv_can_recv(&a, &m, 1000), 1);
    ck_assert_uint_eq(m.frame.id, 0x200u);
    ck_assert_uint_eq(m.frame.data[0], 0xFFu);
    ck_assert_int_eq(marv_can_recv(&a, &m, 1000), 1);
    ck_assert_uint_eq(m.frame.id, 0x400u);
    ck_assert_uint_eq(m.frame.data[0], 0xAAu);
    ck_assert_int_eq(marv_can_recv(&a, &m, 1000), 1);
    ck_assert_uint_eq(m.frame.id, 0x12345678u);
    ck_assert_uint_eq(m.flags, MARV_CAN_F_EXT);
    ck_assert_int_eq(marv_can_recv(&a, &m, 1000), 1);
    ck_assert_uint_eq(m.frame.id, 0x300u);
    ck_assert_uint_eq(m.frame.len, 0u);
    ck_assert_int_eq(marv_can_recv(&a, &m, 20), 0);
    {
        const marv_can_stats *s = marv_can_get_stats(&a);
        ck_assert_uint_eq(s->rx_frames, 5u);
        ck_assert_uint_eq(s->slcan_nak, 1u);
        /* junk1 prefix 6, "hello world" 11, "t12" 3, "t100" 4, long junk 150 */
        ck_assert_uint_eq(s->rx_garbage_bytes, 6u + 11u + 3u + 4u + 150u);
        ck_assert_uint_ge(s->rx_malformed, 4u);
    }
    marv_can_close(&a);
    close(master);
}
END_TEST

START_TEST(test_partial_lines)
{
    marv_can_transport a;
    marv_can_msg m;
    int master;
    size_t i;
    const char line[] = "t1008E80318FC010050C5\r";
    pty_pair(&a, NULL, NULL, NULL, &master);
    /* half a line: nothing yet */
    raw_write(master, line, 10u);
    ck_assert_int_eq(marv_can_recv(&a, &m, 30), 0);
    raw_write(master, line + 10, sizeof line - 1u - 10u);
    ck_assert_int_eq(marv_can_recv(&a, &m, 1000), 1);
    ck_assert_uint_eq(m.frame.id, 0x100u);
    ck_assert_uint_eq(m.frame.data[7], 0xC5u);
    /* byte by byte, receiving in between */
    for (i = 0u; i < sizeof line - 1u; ++i) {
        raw_write(master, line + i, 1u);
        if (i + 2u < sizeof line) {
            ck_assert_int_eq(marv_can_recv(&a, &m, 2), 0);
        }
    }
    ck_assert_int_eq(marv_can_recv(&a, &m, 1000), 1);
    ck_assert_uint_eq(m.frame.id, 0x100u);
    ck_assert_uint_eq(m.frame.len, 8u);
    ck_assert_uint_eq(m.frame.data[0], 0xE8u);
    ck_assert_uint_eq(marv_can_get_stats(&a)->rx_malformed, 0u);
    marv_can_close(&a);
    close(master);
}
END_TEST

/* Outgoing partial writes: the sender fills the pty until write() blocks (EAGAIN / short
 * writes); a reader that starts late must still get every frame intact and in order. */
#define N_FLOOD 20000
typedef struct {
    marv_can_transport *rx;
    int got;
    int bad;
} reader_arg;

static void *reader(void *p)
{
    reader_arg *r = p;
    marv_can_msg m;
    msleep(200);
    while (r->got < N_FLOOD) {
        const int rc = marv_can_recv(r->rx, &m, 2000);
        uint32_t seq;
        if (rc != 1) {
            break;
        }
        seq = (uint32_t)m.frame.data[0] | ((uint32_t)m.frame.data[1] << 8) |
              ((uint32_t)m.frame.data[2] << 16);
        if (seq != (uint32_t)r->got || m.frame.len != 8u) {
            r->bad++;
        }
        r->got++;
    }
    return NULL;
}

START_TEST(test_partial_writes_backpressure)
{
    marv_can_transport a, b;
    marv_can_options oa;
    marv_can_frame f;
    pthread_t th;
    reader_arg r;
    int i;
    marv_can_default_options(&oa);
    oa.send_timeout_ms = 5000;
    oa.accept_all = 1;
    pty_pair(&a, &oa, &b, &oa, NULL);
    r.rx = &b;
    r.got = 0;
    r.bad = 0;
    ck_assert_int_eq(pthread_create(&th, NULL, reader, &r), 0);
    memset(&f, 0xEE, sizeof f);
    f.id = 0x123u;
    f.len = 8u;
    for (i = 0; i < N_FLOOD; ++i) {
        f.data[0] = (uint8_t)i;
        f.data[1] = (uint8_t)(i >> 8);
        f.data[2] = (uint8_t)(i >> 16);
        ck_assert_int_eq(marv_can_send(&a, &f), 0);
    }
    pthread_join(th, NULL);
    ck_assert_int_eq(r.got, N_FLOOD);
    ck_assert_int_eq(r.bad, 0);
    /* the pty filled up: the sender had to wait / continue partial writes */
    ck_assert_uint_gt(marv_can_get_stats(&a)->tx_retries, 0u);
    ck_assert_uint_eq(marv_can_get_stats(&a)->tx_dropped, 0u);
    ck_assert_uint_eq(marv_can_get_stats(&b)->rx_malformed, 0u);
    marv_can_close(&a);
    marv_can_close(&b);
}
END_TEST

START_TEST(test_write_timeout_counts_drop)
{
    marv_can_transport a;
    marv_can_options oa;
    marv_can_frame f;
    int master, i, rc = 0;
    marv_can_default_options(&oa);
    oa.send_timeout_ms = 10;
    pty_pair(&a, &oa, NULL, NULL, &master); /* nobody reads the master */
    memset(&f, 0, sizeof f);
    f.id = 0x100u;
    f.len = 8u;
    for (i = 0; i < 100000 && rc == 0; ++i) {
        rc = marv_can_send(&a, &f);
    }
    ck_assert_int_eq(rc, MARV_CAN_E_TIMEOUT);
    ck_assert_uint_eq(marv_can_get_stats(&a)->tx_dropped, 1u);
    ck_assert_ptr_nonnull(strstr(marv_can_error(&a), "stalled"));
    marv_can_close(&a);
    close(master);
}
END_TEST

/* ------------------------------------------------------------------ adapter roles */
START_TEST(test_device_role_answers_commands)
{
    marv_can_transport host, dev;
    marv_can_options oh, od;
    marv_can_msg m;
    char buf[64];
    int master;
    marv_can_default_options(&oh);
    oh.bitrate = 500000u; /* host sends C, S6, O like slcand -o -c -s6 */
    marv_can_default_options(&od);
    od.slcan_device = 1;
    {
        int s;
        char path[128];
        ck_assert_int_eq(marv_slcan_openpty(&master, &s, path, sizeof path, NULL, 0u), 0);
        ck_assert_int_eq(marv_can_open_slcan_fd(&dev, master, "dev", &od), 0);
        ck_assert_int_eq(marv_can_open_slcan(&host, path, &oh), 0);
        close(s);
    }
    ck_assert_int_eq(marv_can_recv(&dev, &m, 100), 0); /* consumes C, S6, O and answers */
    ck_assert_uint_eq(marv_can_get_stats(&dev)->slcan_commands, 3u);
    ck_assert_int_eq(marv_can_recv(&host, &m, 50), 0); /* three "\r" answers, ignored */
    ck_assert_uint_eq(marv_can_get_stats(&host)->rx_malformed, 0u);
    /* frames still pass both ways */
    {
        marv_can_frame f;
        const marv_msg_stop s = {1u};
        marv_proto_pack_stop(&s, &f);
        ck_assert_int_eq(marv_can_send(&host, &f), 0);
        ck_assert_int_eq(marv_can_recv(&dev, &m, 500), 1);
        ck_assert_uint_eq(m.frame.id, MARV_PROTO_ID_STOP);
        ck_assert_int_eq(marv_can_send(&dev, &f), 0);
        ck_assert_int_eq(marv_can_recv(&host, &m, 500), 1);
        ck_assert_uint_eq(m.frame.id, MARV_PROTO_ID_STOP);
    }
    marv_can_close(&host); /* sends "C\r", then the last slave descriptor is closed */
    ck_assert_int_eq(marv_can_recv(&dev, &m, 50), MARV_CAN_E_CLOSED); /* answered, then EOF */
    ck_assert_uint_eq(marv_can_get_stats(&dev)->slcan_commands, 4u);
    marv_can_close(&dev);

    /* version / unknown commands, seen from a raw peer */
    {
        int s;
        char path[128];
        ck_assert_int_eq(marv_slcan_openpty(&master, &s, path, sizeof path, NULL, 0u), 0);
        ck_assert_int_eq(marv_can_open_slcan(&dev, path, &od), 0);
        close(s);
        raw_write(master, "V\rN\rF\rYzz\rS9\r", 13u);
        ck_assert_int_eq(marv_can_recv(&dev, &m, 50), 0);
        raw_read(master, buf, sizeof buf, 50);
        ck_assert_str_eq(buf, "V1013\rNMARV\rF00\r\a\a");
        marv_can_close(&dev);
        close(master);
    }
}
END_TEST

START_TEST(test_host_status_and_hangup)
{
    marv_can_transport a;
    marv_can_msg m;
    int master;
    pty_pair(&a, NULL, NULL, NULL, &master);
    raw_write(master, "F05\rz\rV1013\r", 12u);
    ck_assert_int_eq(marv_can_recv(&a, &m, 500), 2);
    ck_assert_uint_eq(m.flags, MARV_CAN_F_ERR);
    ck_assert_uint_eq(m.frame.data[0], 0x05u);
    ck_assert_ptr_nonnull(strstr(marv_can_status(&a), "rx-fifo-full"));
    ck_assert_ptr_nonnull(strstr(marv_can_status(&a), "error-warning"));
    ck_assert_int_eq(marv_can_recv(&a, &m, 20), 0); /* z and V answers are ignored */
    ck_assert_uint_eq(marv_can_get_stats(&a)->rx_malformed, 0u);
    close(master); /* the other end goes away */
    ck_assert_int_eq(marv_can_recv(&a, &m, 500), MARV_CAN_E_CLOSED);
    ck_assert_ptr_nonnull(strstr(marv_can_error(&a), "closed"));
    marv_can_close(&a);
}
END_TEST

/* ------------------------------------------------------------------ common paths */
START_TEST(test_open_errors_and_dispatch)
{
    marv_can_transport t;
    marv_can_options o;
    marv_can_frame f;
    marv_can_msg m;
    const uint32_t bad_ids[] = {0x800u};
    ck_assert_int_eq(marv_can_open(&t, "slcan:/nonexistent/ttyMARV", NULL), MARV_CAN_E_NODEV);
    ck_assert_ptr_nonnull(strstr(marv_can_error(&t), "/nonexistent/ttyMARV"));
    ck_assert_int_eq(marv_can_open(&t, "/nonexistent/ttyMARV", NULL), MARV_CAN_E_NODEV);
    ck_assert_int_eq(marv_can_open(&t, "", NULL), MARV_CAN_E_PARAM);
    ck_assert_int_eq(marv_can_open(&t, NULL, NULL), MARV_CAN_E_PARAM);
    ck_assert_int_eq(marv_can_open_slcan_fd(&t, -1, "x", NULL), MARV_CAN_E_PARAM);
    ck_assert_int_eq(marv_can_open_socketcan(&t, "an-interface-name-too-long", NULL),
                     MARV_CAN_E_PARAM);
    marv_can_default_options(&o);
    o.ids = bad_ids;
    o.n_ids = 1u;
    {
        int mfd, sfd;
        ck_assert_int_eq(marv_slcan_openpty(&mfd, &sfd, NULL, 0u, NULL, 0u), 0);
        ck_assert_int_eq(marv_can_open_slcan_fd(&t, sfd, "x", &o), MARV_CAN_E_PARAM);
        ck_assert_ptr_nonnull(strstr(marv_can_error(&t), "11-bit"));
        o.ids = NULL;
        o.n_ids = 0u;
        o.baud = 12345u;
        ck_assert_int_eq(marv_can_open_slcan_fd(&t, mfd, "x", &o), MARV_CAN_E_PARAM);
        ck_assert_ptr_nonnull(strstr(marv_can_error(&t), "baud"));
    }
    /* a closed transport refuses politely */
    memset(&t, 0, sizeof t);
    t.fd = -1;
    memset(&f, 0, sizeof f);
    ck_assert_int_eq(marv_can_send(&t, &f), MARV_CAN_E_NOTOPEN);
    ck_assert_int_eq(marv_can_recv(&t, &m, 0), MARV_CAN_E_NOTOPEN);
    f.len = 9u;
    ck_assert_int_eq(marv_can_send(&t, &f), MARV_CAN_E_PARAM);
    ck_assert_int_eq(marv_can_send(NULL, &f), MARV_CAN_E_PARAM);
    ck_assert_str_eq(marv_can_strerror(MARV_CAN_E_NOSUPPORT),
                     "no SocketCAN support in this kernel");
    ck_assert_str_eq(marv_can_strerror(0), "ok");
}
END_TEST

START_TEST(test_describe_error_frame)
{
    char buf[256];
    uint8_t d[8] = {0, 0x10 | 0x20, 0x04 | 0x80, 0x0A, 0, 0, 97, 130};
    /* CAN_ERR_CRTL | CAN_ERR_PROT | CAN_ERR_BUSOFF | CAN_ERR_CNT (linux/can/error.h values) */
    marv_can_describe_error(0x04u | 0x08u | 0x40u | 0x200u, d, buf, sizeof buf);
    ck_assert_ptr_nonnull(strstr(buf, "rx-error-passive"));
    ck_assert_ptr_nonnull(strstr(buf, "tx-error-passive"));
    ck_assert_ptr_nonnull(strstr(buf, "stuff"));
    ck_assert_ptr_nonnull(strstr(buf, "on-tx"));
    ck_assert_ptr_nonnull(strstr(buf, "bus-off"));
    ck_assert_ptr_nonnull(strstr(buf, "tx-errors=97 rx-errors=130"));
    marv_can_describe_error(0x20u, d, buf, sizeof buf);
    ck_assert_ptr_nonnull(strstr(buf, "no-ack"));
    /* truncation is safe */
    ck_assert_uint_le(marv_can_describe_error(0x1FFu, d, buf, 10u), 9u);
    ck_assert_uint_eq(strlen(buf), marv_can_describe_error(0x1FFu, d, buf, 10u));
}
END_TEST

static Suite *slcan_suite(void)
{
    Suite *s = suite_create("slcan");
    TCase *tc = tcase_create("pty");
    tcase_set_timeout(tc, 30);
    tcase_add_test(tc, test_format_lines);
    tcase_add_test(tc, test_parse_lines);
    tcase_add_test(tc, test_roundtrip_all_frames);
    tcase_add_test(tc, test_software_filter);
    tcase_add_test(tc, test_garbage_resync);
    tcase_add_test(tc, test_partial_lines);
    tcase_add_test(tc, test_partial_writes_backpressure);
    tcase_add_test(tc, test_write_timeout_counts_drop);
    tcase_add_test(tc, test_device_role_answers_commands);
    tcase_add_test(tc, test_host_status_and_hangup);
    tcase_add_test(tc, test_open_errors_and_dispatch);
    tcase_add_test(tc, test_describe_error_frame);
    suite_add_tcase(s, tc);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(slcan_suite());
    int failed;
    srunner_run_all(sr, CK_NORMAL);
    failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}
