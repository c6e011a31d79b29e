/* Unit tests of marv_slcan (the Lawicel ASCII codec of the core): frame lines written out by hand
 * from the format (type letter, 3 or 8 upper-case hex digits of id, one DLC digit, two hex
 * digits per data byte, optional 4-digit time stamp, '\r'), every malformed case with its own
 * error code, the line receiver with split, merged, garbage, BEL and over-long input (byte
 * counts worked out by hand), and the device responder for every command in both channel
 * states. The expectations are literal strings and numbers, never the module's own output. */
#include <check.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "marv/marv_slcan.h"

static marv_can_frame mkframe(uint32_t id, uint8_t len, const uint8_t *data)
{
    marv_can_frame f;
    memset(&f, 0, sizeof f);
    f.id = id;
    f.len = len;
    if (data != NULL) {
        memcpy(f.data, data, len);
    }
    return f;
}

/* ------------------------------------------------------------------ format */
START_TEST(test_format_hand_written_lines)
{
    char buf[MARV_SLCAN_OUT_MAX];
    const uint8_t d8[8] = {0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0x07, 0x08};
    const uint8_t dead[2] = {0xDE, 0xAD};
    const uint8_t dead3[3] = {0xDE, 0xAD, 0x00};
    const uint8_t ff[1] = {0xFF};
    marv_can_frame f = mkframe(0x110u, 8u, d8);

    ck_assert_uint_eq(marv_slcan_format(&f, 0u, buf, sizeof buf), 22u);
    ck_assert_str_eq(buf, "t11080102030405060708\r");
    /* a 29-bit id is written with 8 digits and 'T' */
    f = mkframe(0x1ABCDEF0u, 2u, dead);
    ck_assert_uint_eq(marv_slcan_format(&f, 0u, buf, sizeof buf), 15u);
    ck_assert_str_eq(buf, "T1ABCDEF02DEAD\r");
    /* the EXT flag makes a small id extended */
    f = mkframe(0x5u, 0u, NULL);
    ck_assert_uint_eq(marv_slcan_format(&f, MARV_SLCAN_F_EXT, buf, sizeof buf), 11u);
    ck_assert_str_eq(buf, "T000000050\r");
    /* DLC 0 standard; highest 11-bit id */
    f = mkframe(0x7FFu, 0u, NULL);
    ck_assert_uint_eq(marv_slcan_format(&f, 0u, buf, sizeof buf), 6u);
    ck_assert_str_eq(buf, "t7FF0\r");
    /* 0x800 no longer fits 11 bits: extended */
    f = mkframe(0x800u, 0u, NULL);
    marv_slcan_format(&f, 0u, buf, sizeof buf);
    ck_assert_str_eq(buf, "T000008000\r");
    /* remote requests carry the DLC, no data */
    f = mkframe(0x7FFu, 3u, dead3);
    ck_assert_uint_eq(marv_slcan_format(&f, MARV_SLCAN_F_RTR, buf, sizeof buf), 6u);
    ck_assert_str_eq(buf, "r7FF3\r");
    f = mkframe(0x100u, 8u, NULL);
    marv_slcan_format(&f, MARV_SLCAN_F_RTR | MARV_SLCAN_F_EXT, buf, sizeof buf);
    ck_assert_str_eq(buf, "R000001008\r");
    /* bits other than EXT/RTR are ignored (the Linux port passes its message flags) */
    f = mkframe(0x123u, 1u, ff);
    marv_slcan_format(&f, 0x04u | 0x08u, buf, sizeof buf);
    ck_assert_str_eq(buf, "t1231FF\r");
    /* time stamp suffix: 0xEA5F = 59999 ms */
    f = mkframe(0x001u, 1u, ff);
    ck_assert_uint_eq(marv_slcan_format_ts(&f, 0u, 0xEA5Fu, buf, sizeof buf), 12u);
    ck_assert_str_eq(buf, "t0011FFEA5F\r");
    ck_assert_uint_eq(marv_slcan_format_ts(&f, 0u, 0u, buf, sizeof buf), 12u);
    ck_assert_str_eq(buf, "t0011FF0000\r");
}
END_TEST

START_TEST(test_format_rejects)
{
    char buf[MARV_SLCAN_OUT_MAX];
    const uint8_t d8[8] = {0};
    marv_can_frame f = mkframe(0x123u, 0u, NULL);
    /* "t1230\r" is 6 characters: needs 7 with the NUL */
    ck_assert_uint_eq(marv_slcan_format(&f, 0u, buf, 7u), 6u);
    ck_assert_uint_eq(marv_slcan_format(&f, 0u, buf, 6u), 0u);
    ck_assert_uint_eq(marv_slcan_format(&f, 0u, buf, 0u), 0u);
    /* 8 data bytes, 29-bit id, time stamp: the longest line, 30 + '\r' + NUL = 32 */
    f = mkframe(0x1FFFFFFFu, 8u, d8);
    ck_assert_uint_eq(marv_slcan_format_ts(&f, 0u, 0x1234u, buf, 32u), 31u);
    ck_assert_uint_eq(marv_slcan_format_ts(&f, 0u, 0x1234u, buf, 31u), 0u);
    f.len = 9u;
    ck_assert_uint_eq(marv_slcan_format(&f, 0u, buf, sizeof buf), 0u);
    f.len = 1u;
    f.id = 0x20000000u;
    ck_assert_uint_eq(marv_slcan_format(&f, 0u, buf, sizeof buf), 0u);
    f.id = 0x1u;
    ck_assert_uint_eq(marv_slcan_format_ts(&f, 0u, 0x10000u, buf, sizeof buf), 0u);
    ck_assert_uint_eq(marv_slcan_format(NULL, 0u, buf, sizeof buf), 0u);
    ck_assert_uint_eq(marv_slcan_format(&f, 0u, NULL, sizeof buf), 0u);
}
END_TEST

/* ------------------------------------------------------------------ decode */
#define DEC(s) marv_slcan_decode(s, strlen(s), &f, &fl, &ts)

START_TEST(test_decode_valid_lines)
{
    marv_can_frame f;
    uint32_t fl;
    int32_t ts;
    ck_assert_int_eq(DEC("t11080102030405060708"), MARV_OK);
    ck_assert_uint_eq(f.id, 0x110u);
    ck_assert_uint_eq(f.len, 8u);
    ck_assert_uint_eq(f.data[0], 0x01u);
    ck_assert_uint_eq(f.data[7], 0x08u);
    ck_assert_uint_eq(fl, 0u);
    ck_assert_int_eq(ts, -1);
    /* lower-case hex, time stamp returned */
    ck_assert_int_eq(DEC("t1a02bbcc04d2"), MARV_OK);
    ck_assert_uint_eq(f.id, 0x1A0u);
    ck_assert_uint_eq(f.len, 2u);
    ck_assert_uint_eq(f.data[0], 0xBBu);
    ck_assert_uint_eq(f.data[1], 0xCCu);
    ck_assert_uint_eq(f.data[2], 0u);
    ck_assert_int_eq(ts, 1234);
    /* DLC 0 */
    ck_assert_int_eq(DEC("t0000"), MARV_OK);
    ck_assert_uint_eq(f.id, 0u);
    ck_assert_uint_eq(f.len, 0u);
    /* extended, widest id */
    ck_assert_int_eq(DEC("T1FFFFFFF1AA"), MARV_OK);
    ck_assert_uint_eq(f.id, 0x1FFFFFFFu);
    ck_assert_uint_eq(f.data[0], 0xAAu);
    ck_assert_uint_eq(fl, MARV_SLCAN_F_EXT);
    /* extended with a small id stays extended */
    ck_assert_int_eq(DEC("T000000050"), MARV_OK);
    ck_assert_uint_eq(f.id, 5u);
    ck_assert_uint_eq(fl, MARV_SLCAN_F_EXT);
    /* RTR: DLC without data, data zero */
    ck_assert_int_eq(DEC("r1238"), MARV_OK);
    ck_assert_uint_eq(f.id, 0x123u);
    ck_assert_uint_eq(f.len, 8u);
    ck_assert_uint_eq(f.data[0], 0u);
    ck_assert_uint_eq(fl, MARV_SLCAN_F_RTR);
    ck_assert_int_eq(DEC("R000000010"), MARV_OK);
    ck_assert_uint_eq(f.id, 1u);
    ck_assert_uint_eq(fl, MARV_SLCAN_F_EXT | MARV_SLCAN_F_RTR);
    ck_assert_int_eq(DEC("r7FF0FFFF"), MARV_OK); /* RTR with time stamp 0xFFFF */
    ck_assert_int_eq(ts, 65535);
    /* flags and timestamp may be NULL */
    ck_assert_int_eq(marv_slcan_decode("t0011FF", 7u, &f, NULL, NULL), MARV_OK);
    ck_assert_uint_eq(f.data[0], 0xFFu);
    /* only len characters count: the rest of the buffer is not looked at */
    ck_assert_int_eq(marv_slcan_decode("t0000garbage", 5u, &f, &fl, &ts), MARV_OK);
}
END_TEST

START_TEST(test_decode_every_malformed_case)
{
    marv_can_frame f;
    uint32_t fl;
    int32_t ts;
    ck_assert_int_eq(DEC(""), MARV_SLCAN_E_LENGTH);
    ck_assert_int_eq(DEC("x1000"), MARV_SLCAN_E_TYPE);
    ck_assert_int_eq(DEC("V"), MARV_SLCAN_E_TYPE);
    ck_assert_int_eq(DEC("t"), MARV_SLCAN_E_LENGTH);
    ck_assert_int_eq(DEC("t10"), MARV_SLCAN_E_LENGTH);
    ck_assert_int_eq(DEC("t100"), MARV_SLCAN_E_LENGTH);        /* no DLC */
    ck_assert_int_eq(DEC("T1234567"), MARV_SLCAN_E_LENGTH);    /* 7 id digits */
    ck_assert_int_eq(DEC("T12345678"), MARV_SLCAN_E_LENGTH);   /* 8 digits, no DLC */
    ck_assert_int_eq(DEC("tG001"), MARV_SLCAN_E_HEX);          /* bad id digit */
    ck_assert_int_eq(DEC("T1234567Z0"), MARV_SLCAN_E_HEX);
    ck_assert_int_eq(DEC("t8001AA"), MARV_SLCAN_E_ID);         /* 11-bit id > 0x7FF */
    ck_assert_int_eq(DEC("tFFF0"), MARV_SLCAN_E_ID);
    ck_assert_int_eq(DEC("T200000001AA"), MARV_SLCAN_E_ID);    /* 29-bit id > 0x1FFFFFFF */
    ck_assert_int_eq(DEC("t1009AABBCCDDEEFF001122"), MARV_SLCAN_E_DLC); /* DLC 9 */
    ck_assert_int_eq(DEC("t100A"), MARV_SLCAN_E_DLC);
    ck_assert_int_eq(DEC("t100-"), MARV_SLCAN_E_DLC);
    ck_assert_int_eq(DEC("r1239"), MARV_SLCAN_E_DLC);
    ck_assert_int_eq(DEC("t1002AAB"), MARV_SLCAN_E_LENGTH);    /* short data */
    ck_assert_int_eq(DEC("t1002AABBC"), MARV_SLCAN_E_LENGTH);  /* one digit too many */
    ck_assert_int_eq(DEC("t1002AABB123"), MARV_SLCAN_E_LENGTH); /* 3-digit time stamp */
    ck_assert_int_eq(DEC("t1002AABB12345"), MARV_SLCAN_E_LENGTH);
    ck_assert_int_eq(DEC("t11080102030405060708AA"), MARV_SLCAN_E_LENGTH); /* 9 bytes */
    ck_assert_int_eq(DEC("r1232AA"), MARV_SLCAN_E_LENGTH);     /* RTR with data */
    ck_assert_int_eq(DEC("t1002AAXB"), MARV_SLCAN_E_HEX);      /* bad data digit */
    ck_assert_int_eq(DEC("t1002 ABB"), MARV_SLCAN_E_HEX);
    ck_assert_int_eq(DEC("t1002AABB12G4"), MARV_SLCAN_E_HEX);  /* bad time stamp digit */
    ck_assert_int_eq(marv_slcan_decode(NULL, 3u, &f, &fl, &ts), MARV_E_NULL);
    ck_assert_int_eq(marv_slcan_decode("t0000", 5u, NULL, &fl, &ts), MARV_E_NULL);
    /* nothing is written on error */
    memset(&f, 0x5A, sizeof f);
    fl = 77u;
    ts = 77;
    ck_assert_int_eq(DEC("t1002AAXB"), MARV_SLCAN_E_HEX);
    ck_assert_uint_eq(f.id, 0x5A5A5A5Au);
    ck_assert_uint_eq(f.data[0], 0x5Au);
    ck_assert_uint_eq(fl, 77u);
    ck_assert_int_eq(ts, 77);
}
END_TEST
#undef DEC

START_TEST(test_parse_predicate_and_round_trips)
{
    static const struct {
        uint32_t id;
        uint8_t len;
        uint32_t flags;
        const char *line;
    } cases[] = {
        {0x000u, 0u, 0u, "t0000"},
        {0x7FFu, 1u, 0u, "t7FF100"},
        {0x110u, 8u, 0u, "t11080102030405060708"},
        {0x1FFFFFFFu, 8u, MARV_SLCAN_F_EXT, "T1FFFFFFF80102030405060708"},
        {0x00000000u, 0u, MARV_SLCAN_F_EXT, "T000000000"},
        {0x321u, 4u, MARV_SLCAN_F_RTR, "r3214"},
        {0x12345u, 0u, MARV_SLCAN_F_RTR | MARV_SLCAN_F_EXT, "R000123450"},
    };
    size_t i;
    for (i = 0u; i < sizeof cases / sizeof cases[0]; ++i) {
        marv_can_frame f, g;
        uint32_t fl = 99u;
        char buf[MARV_SLCAN_OUT_MAX];
        uint8_t k;
        f = mkframe(cases[i].id, cases[i].len, NULL);
        for (k = 0u; k < cases[i].len && (cases[i].flags & MARV_SLCAN_F_RTR) == 0u; ++k) {
            f.data[k] = (uint8_t)(k + 1u); /* 01 02 03 ... as in the literal lines */
        }
        if (cases[i].len == 1u) {
            f.data[0] = 0u; /* "t7FF100" */
        }
        ck_assert_uint_eq(marv_slcan_format(&f, cases[i].flags, buf, sizeof buf),
                          strlen(cases[i].line) + 1u);
        ck_assert_uint_eq((uint8_t)buf[strlen(cases[i].line)], (uint8_t)'\r');
        ck_assert_int_eq(memcmp(buf, cases[i].line, strlen(cases[i].line)), 0);
        ck_assert_int_eq(marv_slcan_parse(cases[i].line, strlen(cases[i].line), &g, &fl), 1);
        ck_assert_uint_eq(g.id, cases[i].id);
        ck_assert_uint_eq(g.len, cases[i].len);
        ck_assert_uint_eq(fl, cases[i].flags);
        ck_assert_int_eq(memcmp(g.data, f.data, 8u), 0);
    }
    {
        marv_can_frame g;
        ck_assert_int_eq(marv_slcan_parse("t12", 3u, &g, NULL), 0);
        ck_assert_int_eq(marv_slcan_parse("t0000", 5u, NULL, NULL), 0);
    }
}
END_TEST

START_TEST(test_scan_skips_garbage_in_front)
{
    marv_can_frame f;
    uint32_t fl;
    size_t sk = 99u;
    const char glued[] = "xx\x01zzt1002AABB"; /* 5 garbage bytes, then a frame */
    ck_assert_int_eq(marv_slcan_scan(glued, strlen(glued), &f, &fl, &sk), MARV_OK);
    ck_assert_uint_eq(sk, 5u);
    ck_assert_uint_eq(f.id, 0x100u);
    ck_assert_uint_eq(f.data[1], 0xBBu);
    ck_assert_int_eq(marv_slcan_scan("t1000", 5u, &f, &fl, &sk), MARV_OK);
    ck_assert_uint_eq(sk, 0u);
    /* a broken frame, then a good one: found at the second 't' */
    ck_assert_int_eq(marv_slcan_scan("t12t1001AA", 10u, &f, &fl, &sk), MARV_OK);
    ck_assert_uint_eq(sk, 3u);
    ck_assert_uint_eq(f.data[0], 0xAAu);
    /* 'r' inside garbage that is no frame: the offset-0 reason comes back */
    ck_assert_int_eq(marv_slcan_scan("hello world", 11u, &f, &fl, &sk), MARV_SLCAN_E_TYPE);
    ck_assert_int_eq(marv_slcan_scan("t12", 3u, &f, &fl, &sk), MARV_SLCAN_E_LENGTH);
    ck_assert_int_eq(marv_slcan_scan(NULL, 3u, &f, &fl, &sk), MARV_E_NULL);
    ck_assert_int_eq(marv_slcan_scan("t0000", 5u, &f, NULL, NULL), MARV_OK);
}
END_TEST

START_TEST(test_bitrate_codes)
{
    ck_assert_int_eq(marv_slcan_bitrate_code(10000u), 0);
    ck_assert_int_eq(marv_slcan_bitrate_code(20000u), 1);
    ck_assert_int_eq(marv_slcan_bitrate_code(50000u), 2);
    ck_assert_int_eq(marv_slcan_bitrate_code(100000u), 3);
    ck_assert_int_eq(marv_slcan_bitrate_code(125000u), 4);
    ck_assert_int_eq(marv_slcan_bitrate_code(250000u), 5);
    ck_assert_int_eq(marv_slcan_bitrate_code(500000u), 6);
    ck_assert_int_eq(marv_slcan_bitrate_code(800000u), 7);
    ck_assert_int_eq(marv_slcan_bitrate_code(1000000u), 8);
    ck_assert_int_eq(marv_slcan_bitrate_code(0u), -1);
    ck_assert_int_eq(marv_slcan_bitrate_code(33333u), -1);
    ck_assert_uint_eq(marv_slcan_bitrate_of_code(0), 10000u);
    ck_assert_uint_eq(marv_slcan_bitrate_of_code(6), 500000u);
    ck_assert_uint_eq(marv_slcan_bitrate_of_code(8), 1000000u);
    ck_assert_uint_eq(marv_slcan_bitrate_of_code(-1), 0u);
    ck_assert_uint_eq(marv_slcan_bitrate_of_code(9), 0u);
}
END_TEST

/* ------------------------------------------------------------------ line receiver */
/* Feed a C string; returns the event, *used the bytes consumed. */
static int feed(marv_slcan_rx *rx, const char *s, size_t *used)
{
    return marv_slcan_rx_feed(rx, (const uint8_t *)s, strlen(s), used);
}

START_TEST(test_rx_split_and_merged_lines)
{
    marv_slcan_rx rx;
    size_t used;
    const char two[] = "t1000\rT000000011AA\r";
    ck_assert_int_eq(marv_slcan_rx_init(&rx), MARV_OK);
    /* split: nothing until the terminator */
    ck_assert_int_eq(feed(&rx, "t110", &used), MARV_SLCAN_RX_NONE);
    ck_assert_uint_eq(used, 4u);
    ck_assert_int_eq(feed(&rx, "2AA", &used), MARV_SLCAN_RX_NONE);
    ck_assert_int_eq(feed(&rx, "BB\rt2", &used), MARV_SLCAN_RX_LINE);
    ck_assert_uint_eq(used, 3u); /* "BB\r": the rest is fed again by the caller */
    ck_assert_uint_eq(rx.len, 9u);
    ck_assert_str_eq(rx.line, "t1102AABB");
    /* merged: two lines in one buffer, one at a time */
    ck_assert_int_eq(marv_slcan_rx_feed(&rx, (const uint8_t *)two, 19u, &used),
                     MARV_SLCAN_RX_LINE);
    ck_assert_uint_eq(used, 6u);
    ck_assert_str_eq(rx.line, "t1000");
    ck_assert_int_eq(marv_slcan_rx_feed(&rx, (const uint8_t *)two + 6, 13u, &used),
                     MARV_SLCAN_RX_LINE);
    ck_assert_uint_eq(used, 13u);
    ck_assert_str_eq(rx.line, "T000000011AA");
    /* byte by byte */
    {
        const char *l = "t0011FF\r";
        size_t i;
        for (i = 0u; i < 7u; ++i) {
            ck_assert_int_eq(marv_slcan_rx_feed(&rx, (const uint8_t *)l + i, 1u, &used),
                             MARV_SLCAN_RX_NONE);
            ck_assert_uint_eq(used, 1u);
        }
        ck_assert_int_eq(marv_slcan_rx_feed(&rx, (const uint8_t *)l + 7, 1u, &used),
                         MARV_SLCAN_RX_LINE);
        ck_assert_str_eq(rx.line, "t0011FF");
    }
    ck_assert_uint_eq(rx.lines, 4u);
    ck_assert_uint_eq(rx.garbage_bytes, 0u);
    ck_assert_uint_eq(rx.overlong, 0u);
    /* nothing at all */
    ck_assert_int_eq(marv_slcan_rx_feed(&rx, NULL, 0u, &used), MARV_SLCAN_RX_NONE);
    ck_assert_uint_eq(used, 0u);
}
END_TEST

START_TEST(test_rx_terminators)
{
    marv_slcan_rx rx;
    size_t used;
    marv_slcan_rx_init(&rx);
    /* '\n' ends a line too */
    ck_assert_int_eq(feed(&rx, "t1000\n", &used), MARV_SLCAN_RX_LINE);
    ck_assert_str_eq(rx.line, "t1000");
    /* "\r\n": one line; the '\n' alone gives nothing */
    ck_assert_int_eq(feed(&rx, "t2000\r\n", &used), MARV_SLCAN_RX_LINE);
    ck_assert_uint_eq(used, 6u);
    ck_assert_int_eq(feed(&rx, "\n", &used), MARV_SLCAN_RX_NONE);
    ck_assert_uint_eq(used, 1u);
    /* a bare '\r' is an empty line (the OK answer seen from a host) */
    ck_assert_int_eq(feed(&rx, "\r", &used), MARV_SLCAN_RX_LINE);
    ck_assert_uint_eq(rx.len, 0u);
    ck_assert_str_eq(rx.line, "");
    ck_assert_uint_eq(rx.lines, 3u);
}
END_TEST

START_TEST(test_rx_bel_and_garbage)
{
    marv_slcan_rx rx;
    size_t used;
    const char junk[] = "\x01\xff" "zzt1002AABB\r"; /* binary junk stays in the line */
    marv_slcan_rx_init(&rx);
    /* BEL drops the partial line "t10" (3 bytes of garbage) */
    ck_assert_int_eq(feed(&rx, "t10\at1000\r", &used), MARV_SLCAN_RX_BEL);
    ck_assert_uint_eq(used, 4u);
    ck_assert_uint_eq(rx.bels, 1u);
    ck_assert_uint_eq(rx.garbage_bytes, 3u);
    ck_assert_int_eq(feed(&rx, "t1000\r", &used), MARV_SLCAN_RX_LINE);
    ck_assert_str_eq(rx.line, "t1000");
    /* a lone BEL (an adapter's error answer) */
    ck_assert_int_eq(feed(&rx, "\a", &used), MARV_SLCAN_RX_BEL);
    ck_assert_uint_eq(rx.garbage_bytes, 3u);
    ck_assert_uint_eq(rx.bels, 2u);
    /* junk is handed over with the line (the line scan skips it and counts it) */
    ck_assert_int_eq(marv_slcan_rx_feed(&rx, (const uint8_t *)junk, sizeof junk - 1u, &used),
                     MARV_SLCAN_RX_LINE);
    ck_assert_uint_eq(rx.len, 13u);
    ck_assert_uint_eq((uint8_t)rx.line[1], 0xFFu);
}
END_TEST

START_TEST(test_rx_overlong_lines)
{
    marv_slcan_rx rx;
    size_t used;
    char buf[128];
    marv_slcan_rx_init(&rx);
    /* 39 characters is the longest line kept */
    memset(buf, '0', 39u);
    buf[0] = 'M';
    buf[39] = '\r';
    ck_assert_int_eq(marv_slcan_rx_feed(&rx, (const uint8_t *)buf, 40u, &used),
                     MARV_SLCAN_RX_LINE);
    ck_assert_uint_eq(rx.len, 39u);
    ck_assert_uint_eq(rx.overlong, 0u);
    /* 40 characters without any frame letter: discarded to the terminator, all 40 counted */
    memset(buf, '5', 40u);
    buf[40] = '\r';
    ck_assert_int_eq(marv_slcan_rx_feed(&rx, (const uint8_t *)buf, 41u, &used),
                     MARV_SLCAN_RX_OVERLONG);
    ck_assert_uint_eq(used, 41u);
    ck_assert_uint_eq(rx.overlong, 1u);
    ck_assert_uint_eq(rx.garbage_bytes, 40u);
    ck_assert_int_eq(feed(&rx, "t1000\r", &used), MARV_SLCAN_RX_LINE); /* next line fine */
    ck_assert_str_eq(rx.line, "t1000");
    /* 100 digits, no terminator, then a frame: the frame letter ends the discarding */
    memset(buf, '7', 100u);
    memcpy(buf + 100, "t2001AA\r", 9u);
    ck_assert_int_eq(marv_slcan_rx_feed(&rx, (const uint8_t *)buf, 108u, &used),
                     MARV_SLCAN_RX_LINE);
    ck_assert_uint_eq(used, 108u);
    ck_assert_str_eq(rx.line, "t2001AA");
    ck_assert_uint_eq(rx.overlong, 2u);
    ck_assert_uint_eq(rx.garbage_bytes, 140u);
    /* 35 junk bytes glued to a frame (44 characters): at the overflow the part from the 't'
     * on ("t100", 4 characters) is kept, the 35 bytes before it are garbage */
    memset(buf, 'x', 35u);
    memcpy(buf + 35, "t1002AABB\r", 11u);
    ck_assert_int_eq(marv_slcan_rx_feed(&rx, (const uint8_t *)buf, 45u, &used),
                     MARV_SLCAN_RX_LINE);
    ck_assert_str_eq(rx.line, "t1002AABB");
    ck_assert_uint_eq(rx.overlong, 3u);
    ck_assert_uint_eq(rx.garbage_bytes, 175u);
    /* a BEL inside an over-long line ends it too */
    memset(buf, '9', 45u);
    buf[45] = '\a';
    ck_assert_int_eq(marv_slcan_rx_feed(&rx, (const uint8_t *)buf, 46u, &used),
                     MARV_SLCAN_RX_BEL);
    ck_assert_uint_eq(rx.garbage_bytes, 175u + 45u);
    ck_assert_int_eq(feed(&rx, "\r", &used), MARV_SLCAN_RX_LINE); /* fresh, empty */
    ck_assert_uint_eq(rx.len, 0u);
}
END_TEST

START_TEST(test_rx_null_arguments)
{
    marv_slcan_rx rx;
    size_t used;
    const uint8_t b = 'x';
    ck_assert_int_eq(marv_slcan_rx_init(NULL), MARV_E_NULL);
    marv_slcan_rx_init(&rx);
    ck_assert_int_eq(marv_slcan_rx_feed(NULL, &b, 1u, &used), MARV_E_NULL);
    ck_assert_int_eq(marv_slcan_rx_feed(&rx, &b, 1u, NULL), MARV_E_NULL);
    ck_assert_int_eq(marv_slcan_rx_feed(&rx, NULL, 1u, &used), MARV_E_NULL);
}
END_TEST

/* ------------------------------------------------------------------ device */
/* Handle a C-string line, check the event kind and the reply. */
static marv_slcan_event dev_line(marv_slcan_device *d, const char *line, int kind,
                                 const char *reply)
{
    marv_slcan_event ev;
    ck_assert_int_eq(marv_slcan_device_handle(d, line, strlen(line), &ev), MARV_OK);
    ck_assert_msg(ev.kind == kind, "line '%s': kind %d, expected %d", line, ev.kind, kind);
    ck_assert_msg(strcmp(ev.reply, reply) == 0 && ev.reply_len == strlen(reply),
                  "line '%s': wrong reply", line);
    return ev;
}

START_TEST(test_device_init_checks)
{
    marv_slcan_device d;
    marv_slcan_device_config c;
    ck_assert_int_eq(marv_slcan_device_default_config(NULL), MARV_E_NULL);
    ck_assert_int_eq(marv_slcan_device_default_config(&c), MARV_OK);
    ck_assert_uint_eq(c.hw_version, 0x10u);
    ck_assert_uint_eq(c.sw_version, 0x13u);
    ck_assert_str_eq(c.serial, "MARV");
    ck_assert_int_eq(c.bitrate_code, -1);
    ck_assert_int_eq(marv_slcan_device_init(NULL, &c), MARV_E_NULL);
    memcpy(c.serial, "MAR\0", 5u);
    ck_assert_int_eq(marv_slcan_device_init(&d, &c), MARV_SLCAN_E_SERIAL);
    memcpy(c.serial, "MA-V", 5u);
    ck_assert_int_eq(marv_slcan_device_init(&d, &c), MARV_SLCAN_E_SERIAL);
    memcpy(c.serial, "ab09", 5u);
    ck_assert_int_eq(marv_slcan_device_init(&d, &c), MARV_OK);
    c.bitrate_code = 9;
    ck_assert_int_eq(marv_slcan_device_init(&d, &c), MARV_SLCAN_E_BITRATE);
    c.bitrate_code = -2;
    ck_assert_int_eq(marv_slcan_device_init(&d, &c), MARV_SLCAN_E_BITRATE);
    c.bitrate_code = -1;
    c.options = 0x04u;
    ck_assert_int_eq(marv_slcan_device_init(&d, &c), MARV_SLCAN_E_OPTIONS);
    c.options = MARV_SLCAN_DEV_START_OPEN; /* open without a bit rate */
    ck_assert_int_eq(marv_slcan_device_init(&d, &c), MARV_SLCAN_E_BITRATE);
    c.bitrate_code = 6;
    ck_assert_int_eq(marv_slcan_device_init(&d, &c), MARV_OK);
    ck_assert_int_eq(d.state, MARV_SLCAN_OPEN);
    dev_line(&d, "t1000", MARV_SLCAN_EV_FRAME, "");
    /* NULL config: defaults, closed */
    ck_assert_int_eq(marv_slcan_device_init(&d, NULL), MARV_OK);
    ck_assert_int_eq(d.state, MARV_SLCAN_CLOSED);
    ck_assert_int_eq(d.bitrate_code, -1);
    ck_assert_uint_eq(d.acceptance_mask, 0xFFFFFFFFu);
    ck_assert_str_eq(d.cfg.serial, "MARV");
}
END_TEST

START_TEST(test_device_closed_channel_commands)
{
    marv_slcan_device d;
    marv_slcan_event ev;
    ck_assert_int_eq(marv_slcan_device_init(&d, NULL), MARV_OK);
    /* frames and O are refused before the set-up */
    ev = dev_line(&d, "t1000", MARV_SLCAN_EV_ERROR, "\a");
    ck_assert_int_eq(ev.error, MARV_SLCAN_E_CLOSED);
    ev = dev_line(&d, "O", MARV_SLCAN_EV_ERROR, "\a");
    ck_assert_int_eq(ev.error, MARV_SLCAN_E_STATE);
    ev = dev_line(&d, "L", MARV_SLCAN_EV_ERROR, "\a");
    ck_assert_int_eq(ev.error, MARV_SLCAN_E_STATE);
    /* bit rate */
    ev = dev_line(&d, "S6", MARV_SLCAN_EV_COMMAND, "\r");
    ck_assert_int_eq(ev.command, 'S');
    ck_assert_int_eq(d.bitrate_code, 6);
    dev_line(&d, "S0", MARV_SLCAN_EV_COMMAND, "\r");
    ck_assert_int_eq(d.bitrate_code, 0);
    dev_line(&d, "S8", MARV_SLCAN_EV_COMMAND, "\r");
    ck_assert_int_eq(d.bitrate_code, 8);
    ev = dev_line(&d, "S9", MARV_SLCAN_EV_ERROR, "\a");
    ck_assert_int_eq(ev.error, MARV_SLCAN_E_COMMAND);
    ck_assert_int_eq(d.bitrate_code, 8);
    dev_line(&d, "S", MARV_SLCAN_EV_ERROR, "\a");
    dev_line(&d, "S66", MARV_SLCAN_EV_ERROR, "\a");
    dev_line(&d, "Sx", MARV_SLCAN_EV_ERROR, "\a");
    /* BTR0/BTR1 */
    dev_line(&d, "s031C", MARV_SLCAN_EV_COMMAND, "\r");
    ck_assert_uint_eq(d.btr0, 0x03u);
    ck_assert_uint_eq(d.btr1, 0x1Cu);
    ck_assert_int_eq(d.bitrate_code, MARV_SLCAN_BITRATE_BTR);
    dev_line(&d, "s03", MARV_SLCAN_EV_ERROR, "\a");
    dev_line(&d, "s031G", MARV_SLCAN_EV_ERROR, "\a");
    /* time stamps, auto-poll, filters */
    dev_line(&d, "Z1", MARV_SLCAN_EV_COMMAND, "\r");
    ck_assert_int_eq(d.timestamps, 1);
    dev_line(&d, "Z0", MARV_SLCAN_EV_COMMAND, "\r");
    ck_assert_int_eq(d.timestamps, 0);
    dev_line(&d, "Z2", MARV_SLCAN_EV_ERROR, "\a");
    dev_line(&d, "X1", MARV_SLCAN_EV_COMMAND, "\r");
    ev = dev_line(&d, "X0", MARV_SLCAN_EV_ERROR, "\a");
    ck_assert_int_eq(ev.error, MARV_SLCAN_E_UNSUPPORTED);
    dev_line(&d, "X5", MARV_SLCAN_EV_ERROR, "\a");
    dev_line(&d, "W2", MARV_SLCAN_EV_COMMAND, "\r");
    ck_assert_uint_eq(d.filter_mode, 2u);
    dev_line(&d, "M12345678", MARV_SLCAN_EV_COMMAND, "\r");
    ck_assert_uint_eq(d.acceptance_code, 0x12345678u);
    dev_line(&d, "m0000ffff", MARV_SLCAN_EV_COMMAND, "\r");
    ck_assert_uint_eq(d.acceptance_mask, 0x0000FFFFu);
    dev_line(&d, "M123", MARV_SLCAN_EV_ERROR, "\a");
    /* information, any state */
    dev_line(&d, "V", MARV_SLCAN_EV_COMMAND, "V1013\r");
    dev_line(&d, "v", MARV_SLCAN_EV_COMMAND, "v1013\r");
    dev_line(&d, "N", MARV_SLCAN_EV_COMMAND, "NMARV\r");
    dev_line(&d, "F", MARV_SLCAN_EV_COMMAND, "F00\r");
    dev_line(&d, "V1", MARV_SLCAN_EV_ERROR, "\a");
    dev_line(&d, "N1", MARV_SLCAN_EV_ERROR, "\a");
    dev_line(&d, "F1", MARV_SLCAN_EV_ERROR, "\a");
    /* close a closed channel: OK */
    dev_line(&d, "C", MARV_SLCAN_EV_COMMAND, "\r");
    dev_line(&d, "C1", MARV_SLCAN_EV_ERROR, "\a");
    /* not supported, unknown */
    ev = dev_line(&d, "P", MARV_SLCAN_EV_ERROR, "\a");
    ck_assert_int_eq(ev.error, MARV_SLCAN_E_UNSUPPORTED);
    dev_line(&d, "A", MARV_SLCAN_EV_ERROR, "\a");
    dev_line(&d, "U1", MARV_SLCAN_EV_ERROR, "\a");
    dev_line(&d, "Q1", MARV_SLCAN_EV_ERROR, "\a");
    ev = dev_line(&d, "Yzz", MARV_SLCAN_EV_ERROR, "\a");
    ck_assert_int_eq(ev.error, MARV_SLCAN_E_COMMAND);
    ck_assert_int_eq(ev.command, 'Y');
    /* an empty line: nothing, no answer */
    ev = dev_line(&d, "", MARV_SLCAN_EV_NONE, "");
    ck_assert_int_eq(ev.command, 0);
    /* OK above: S6 S0 S8 s031C Z1 Z0 X1 W2 M m V v N F C = 15; BEL: the other 22 lines */
    ck_assert_uint_eq(d.commands, 15u);
    ck_assert_uint_eq(d.errors, 22u);
    ck_assert_uint_eq(d.frames, 0u);
}
END_TEST

START_TEST(test_device_open_channel)
{
    marv_slcan_device d;
    marv_slcan_event ev;
    marv_slcan_device_init(&d, NULL);
    dev_line(&d, "S6", MARV_SLCAN_EV_COMMAND, "\r");
    dev_line(&d, "O", MARV_SLCAN_EV_COMMAND, "\r");
    ck_assert_int_eq(d.state, MARV_SLCAN_OPEN);
    /* set-up commands are refused while open */
    ck_assert_int_eq(dev_line(&d, "O", MARV_SLCAN_EV_ERROR, "\a").error, MARV_SLCAN_E_STATE);
    ck_assert_int_eq(dev_line(&d, "L", MARV_SLCAN_EV_ERROR, "\a").error, MARV_SLCAN_E_STATE);
    ck_assert_int_eq(dev_line(&d, "S4", MARV_SLCAN_EV_ERROR, "\a").error, MARV_SLCAN_E_STATE);
    ck_assert_int_eq(d.bitrate_code, 6);
    dev_line(&d, "s031C", MARV_SLCAN_EV_ERROR, "\a");
    dev_line(&d, "Z1", MARV_SLCAN_EV_ERROR, "\a");
    dev_line(&d, "X1", MARV_SLCAN_EV_ERROR, "\a");
    dev_line(&d, "W0", MARV_SLCAN_EV_ERROR, "\a");
    dev_line(&d, "M00000000", MARV_SLCAN_EV_ERROR, "\a");
    dev_line(&d, "m00000000", MARV_SLCAN_EV_ERROR, "\a");
    /* information still answers */
    dev_line(&d, "V", MARV_SLCAN_EV_COMMAND, "V1013\r");
    dev_line(&d, "N", MARV_SLCAN_EV_COMMAND, "NMARV\r");
    /* frames pass, without an answer by default */
    ev = dev_line(&d, "t1102AABB", MARV_SLCAN_EV_FRAME, "");
    ck_assert_uint_eq(ev.frame.id, 0x110u);
    ck_assert_uint_eq(ev.frame.len, 2u);
    ck_assert_uint_eq(ev.frame.data[0], 0xAAu);
    ck_assert_uint_eq(ev.frame.data[1], 0xBBu);
    ck_assert_uint_eq(ev.flags, 0u);
    ck_assert_uint_eq(ev.skipped, 0u);
    ev = dev_line(&d, "T1234567800", MARV_SLCAN_EV_ERROR, "\a"); /* a digit after DLC 0 */
    ck_assert_int_eq(ev.error, MARV_SLCAN_E_LENGTH);
    ev = dev_line(&d, "T123456780", MARV_SLCAN_EV_FRAME, "");
    ck_assert_uint_eq(ev.frame.id, 0x12345678u);
    ck_assert_uint_eq(ev.flags, MARV_SLCAN_F_EXT);
    ev = dev_line(&d, "r7FF2", MARV_SLCAN_EV_FRAME, "");
    ck_assert_uint_eq(ev.flags, MARV_SLCAN_F_RTR);
    ck_assert_uint_eq(ev.frame.len, 2u);
    ev = dev_line(&d, "R000000013", MARV_SLCAN_EV_FRAME, "");
    ck_assert_uint_eq(ev.flags, MARV_SLCAN_F_RTR | MARV_SLCAN_F_EXT);
    /* garbage in front of a frame is skipped and reported */
    ev = dev_line(&d, "\x01xt3001CC", MARV_SLCAN_EV_FRAME, "");
    ck_assert_uint_eq(ev.skipped, 2u);
    ck_assert_uint_eq(ev.frame.id, 0x300u);
    /* broken frames: BEL with the reason */
    ck_assert_int_eq(dev_line(&d, "t12", MARV_SLCAN_EV_ERROR, "\a").error,
                     MARV_SLCAN_E_LENGTH);
    ck_assert_int_eq(dev_line(&d, "t8001AA", MARV_SLCAN_EV_ERROR, "\a").error,
                     MARV_SLCAN_E_ID);
    ck_assert_int_eq(dev_line(&d, "t1009", MARV_SLCAN_EV_ERROR, "\a").error,
                     MARV_SLCAN_E_DLC);
    ck_assert_int_eq(dev_line(&d, "t1001XY", MARV_SLCAN_EV_ERROR, "\a").error,
                     MARV_SLCAN_E_HEX);
    ck_assert_uint_eq(d.frames, 5u);
    /* close, then frames are refused again; C twice is fine */
    dev_line(&d, "C", MARV_SLCAN_EV_COMMAND, "\r");
    ck_assert_int_eq(d.state, MARV_SLCAN_CLOSED);
    dev_line(&d, "C", MARV_SLCAN_EV_COMMAND, "\r");
    ck_assert_int_eq(dev_line(&d, "t1000", MARV_SLCAN_EV_ERROR, "\a").error,
                     MARV_SLCAN_E_CLOSED);
    /* the bit rate is kept: O works again without S */
    dev_line(&d, "O", MARV_SLCAN_EV_COMMAND, "\r");
    ck_assert_uint_eq(d.frames, 5u);
}
END_TEST

START_TEST(test_device_listen_only_ack_and_status)
{
    marv_slcan_device d;
    marv_slcan_device_config c;
    marv_slcan_event ev;
    marv_slcan_device_default_config(&c);
    c.options = MARV_SLCAN_DEV_ACK_FRAMES;
    c.hw_version = 0xABu;
    c.sw_version = 0x01u;
    memcpy(c.serial, "A1b2", 5u);
    ck_assert_int_eq(marv_slcan_device_init(&d, &c), MARV_OK);
    dev_line(&d, "V", MARV_SLCAN_EV_COMMAND, "VAB01\r");
    dev_line(&d, "v", MARV_SLCAN_EV_COMMAND, "vAB01\r");
    dev_line(&d, "N", MARV_SLCAN_EV_COMMAND, "NA1b2\r");
    dev_line(&d, "S4", MARV_SLCAN_EV_COMMAND, "\r");
    /* listen-only: frames from the host are refused */
    dev_line(&d, "L", MARV_SLCAN_EV_COMMAND, "\r");
    ck_assert_int_eq(d.state, MARV_SLCAN_LISTEN);
    ev = dev_line(&d, "t1000", MARV_SLCAN_EV_ERROR, "\a");
    ck_assert_int_eq(ev.error, MARV_SLCAN_E_LISTEN_ONLY);
    dev_line(&d, "C", MARV_SLCAN_EV_COMMAND, "\r");
    /* with ACK_FRAMES: z for standard, Z for extended (Lawicel auto-poll) */
    dev_line(&d, "O", MARV_SLCAN_EV_COMMAND, "\r");
    dev_line(&d, "t1000", MARV_SLCAN_EV_FRAME, "z\r");
    dev_line(&d, "r1000", MARV_SLCAN_EV_FRAME, "z\r");
    dev_line(&d, "T000001000", MARV_SLCAN_EV_FRAME, "Z\r");
    dev_line(&d, "R000001000", MARV_SLCAN_EV_FRAME, "Z\r");
    /* status flags accumulate until F reports and clears them */
    ck_assert_int_eq(marv_slcan_device_set_status(&d, MARV_SLCAN_STATUS_RX_FULL), MARV_OK);
    ck_assert_int_eq(marv_slcan_device_set_status(&d, MARV_SLCAN_STATUS_OVERRUN), MARV_OK);
    dev_line(&d, "F", MARV_SLCAN_EV_COMMAND, "F09\r");
    dev_line(&d, "F", MARV_SLCAN_EV_COMMAND, "F00\r");
    marv_slcan_device_set_status(&d, MARV_SLCAN_STATUS_BUS_ERROR | MARV_SLCAN_STATUS_TX_FULL);
    dev_line(&d, "F", MARV_SLCAN_EV_COMMAND, "F82\r");
    ck_assert_int_eq(marv_slcan_device_set_status(NULL, 1u), MARV_E_NULL);
    ck_assert_int_eq(marv_slcan_device_handle(NULL, "F", 1u, &ev), MARV_E_NULL);
    ck_assert_int_eq(marv_slcan_device_handle(&d, "F", 1u, NULL), MARV_E_NULL);
    ck_assert_int_eq(marv_slcan_device_handle(&d, NULL, 1u, &ev), MARV_E_NULL);
    ck_assert_int_eq(marv_slcan_device_handle(&d, NULL, 0u, &ev), MARV_OK);
    ck_assert_int_eq(ev.kind, MARV_SLCAN_EV_NONE);
}
END_TEST

START_TEST(test_device_format_towards_host)
{
    marv_slcan_device d;
    char buf[MARV_SLCAN_OUT_MAX];
    size_t n = 99u;
    const uint8_t ab[2] = {0xAA, 0xBB};
    marv_can_frame f = mkframe(0x110u, 2u, ab);
    marv_slcan_device_init(&d, NULL);
    /* closed: not forwarded */
    ck_assert_int_eq(marv_slcan_device_format(&d, &f, 0u, 0u, buf, sizeof buf, &n),
                     MARV_SLCAN_E_CLOSED);
    ck_assert_uint_eq(n, 0u);
    dev_line(&d, "S6", MARV_SLCAN_EV_COMMAND, "\r");
    dev_line(&d, "Z1", MARV_SLCAN_EV_COMMAND, "\r");
    dev_line(&d, "L", MARV_SLCAN_EV_COMMAND, "\r"); /* listen-only still forwards */
    /* time stamp: 61234 ms -> 1234 ms into the minute = 0x04D2 */
    ck_assert_int_eq(marv_slcan_device_format(&d, &f, 0u, 61234u, buf, sizeof buf, &n),
                     MARV_OK);
    ck_assert_uint_eq(n, 14u);
    ck_assert_str_eq(buf, "t1102AABB04D2\r");
    /* 59999 -> EA5F; 60000 -> 0000 */
    marv_slcan_device_format(&d, &f, 0u, 59999u, buf, sizeof buf, &n);
    ck_assert_str_eq(buf, "t1102AABBEA5F\r");
    marv_slcan_device_format(&d, &f, 0u, 60000u, buf, sizeof buf, &n);
    ck_assert_str_eq(buf, "t1102AABB0000\r");
    dev_line(&d, "C", MARV_SLCAN_EV_COMMAND, "\r");
    dev_line(&d, "Z0", MARV_SLCAN_EV_COMMAND, "\r");
    dev_line(&d, "O", MARV_SLCAN_EV_COMMAND, "\r");
    ck_assert_int_eq(marv_slcan_device_format(&d, &f, 0u, 61234u, buf, sizeof buf, &n),
                     MARV_OK);
    ck_assert_str_eq(buf, "t1102AABB\r");
    ck_assert_uint_eq(n, 10u);
    ck_assert_int_eq(marv_slcan_device_format(&d, &f, MARV_SLCAN_F_EXT, 0u, buf, sizeof buf,
                                              &n),
                     MARV_OK);
    ck_assert_str_eq(buf, "T000001102AABB\r");
    /* errors */
    ck_assert_int_eq(marv_slcan_device_format(&d, &f, 0u, 0u, buf, 10u, &n),
                     MARV_SLCAN_E_BUFFER);
    f.len = 9u;
    ck_assert_int_eq(marv_slcan_device_format(&d, &f, 0u, 0u, buf, sizeof buf, &n),
                     MARV_SLCAN_E_FRAME);
    f.len = 2u;
    f.id = 0x20000000u;
    ck_assert_int_eq(marv_slcan_device_format(&d, &f, 0u, 0u, buf, sizeof buf, &n),
                     MARV_SLCAN_E_FRAME);
    ck_assert_int_eq(marv_slcan_device_format(NULL, &f, 0u, 0u, buf, sizeof buf, &n),
                     MARV_E_NULL);
    ck_assert_int_eq(marv_slcan_device_format(&d, NULL, 0u, 0u, buf, sizeof buf, &n),
                     MARV_E_NULL);
    ck_assert_int_eq(marv_slcan_device_format(&d, &f, 0u, 0u, NULL, sizeof buf, &n),
                     MARV_E_NULL);
    ck_assert_int_eq(marv_slcan_device_format(&d, &f, 0u, 0u, buf, sizeof buf, NULL),
                     MARV_E_NULL);
}
END_TEST

/* Receiver and device together, as the firmware's loop uses them: a byte stream with a set-up,
 * frames, junk and an over-long line; every answer collected in order. */
START_TEST(test_receiver_feeds_device)
{
    marv_slcan_rx rx;
    marv_slcan_device d;
    const char in[] = "\r\r\rC\rS6\rO\rt1001AA\rhello\rT000000020\r"
                      "0123456789012345678901234567890123456789012\rV\r";
    char out[128];
    size_t pos = 0u, outlen = 0u, total = sizeof in - 1u;
    int frames = 0, overlong = 0;
    marv_slcan_rx_init(&rx);
    marv_slcan_device_init(&d, NULL);
    while (pos < total) {
        size_t used;
        const int e = marv_slcan_rx_feed(&rx, (const uint8_t *)in + pos, total - pos, &used);
        pos += used;
        if (e == MARV_SLCAN_RX_LINE) {
            marv_slcan_event ev;
            ck_assert_int_eq(marv_slcan_device_handle(&d, rx.line, rx.len, &ev), MARV_OK);
            frames += ev.kind == MARV_SLCAN_EV_FRAME;
            memcpy(out + outlen, ev.reply, ev.reply_len);
            outlen += ev.reply_len;
        } else if (e == MARV_SLCAN_RX_OVERLONG) {
            overlong++;
            out[outlen++] = '\a';
        }
    }
    out[outlen] = '\0';
    /* 3 empty lines: nothing; C S6 O: OK; 2 frames: nothing; hello: BEL; long: BEL; V */
    ck_assert_str_eq(out, "\r\r\r\a\aV1013\r");
    ck_assert_int_eq(frames, 2);
    ck_assert_int_eq(overlong, 1);
    ck_assert_uint_eq(rx.garbage_bytes, 43u);
}
END_TEST

static Suite *slcan_codec_suite(void)
{
    Suite *s = suite_create("slcan_codec");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, test_format_hand_written_lines);
    tcase_add_test(tc, test_format_rejects);
    tcase_add_test(tc, test_decode_valid_lines);
    tcase_add_test(tc, test_decode_every_malformed_case);
    tcase_add_test(tc, test_parse_predicate_and_round_trips);
    tcase_add_test(tc, test_scan_skips_garbage_in_front);
    tcase_add_test(tc, test_bitrate_codes);
    tcase_add_test(tc, test_rx_split_and_merged_lines);
    tcase_add_test(tc, test_rx_terminators);
    tcase_add_test(tc, test_rx_bel_and_garbage);
    tcase_add_test(tc, test_rx_overlong_lines);
    tcase_add_test(tc, test_rx_null_arguments);
    tcase_add_test(tc, test_device_init_checks);
    tcase_add_test(tc, test_device_closed_channel_commands);
    tcase_add_test(tc, test_device_open_channel);
    tcase_add_test(tc, test_device_listen_only_ack_and_status);
    tcase_add_test(tc, test_device_format_towards_host);
    tcase_add_test(tc, test_receiver_feeds_device);
    suite_add_tcase(s, tc);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(slcan_codec_suite());
    int failed;
    srunner_run_all(sr, CK_NORMAL);
    failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}
