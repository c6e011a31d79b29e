/* Unit tests of marv_protocol: CRC-8/SAE-J1850 against published vectors (catalogue check value
 * and residue, AUTOSAR CRC library examples), golden frames worked out by hand from the DBC
 * layout (bit positions in docs/protocol.md; CRCs from an independent Python implementation),
 * pack/unpack round trips over seeded random values, saturation at and beyond every edge,
 * every rejection reason of unpack and of the checker counted separately, and the command
 * watchdog's 300 ms timeout including clock wrap. */
#include <check.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "marv/marv_protocol.h"
#include "test_util.h"

/* Deterministic xorshift32 (seeded): the round trips must be reproducible. */
static uint32_t rng_state;
static uint32_t rnd(void)
{
    uint32_t x = rng_state;
    x ^= x << 13;
    x ^= x >> 17;
    x ^= x << 5;
    rng_state = x;
    return x;
}
static int32_t rnd_range(int32_t lo, int32_t hi) /* inclusive, hi - lo < 2^31 */
{
    const uint32_t span = (uint32_t)(hi - lo) + 1u;
    return lo + (int32_t)(rnd() % span);
}

/* Cheap checks for the long random loops (a Check assertion per comparison is slow where
 * system calls are, e.g. inside the user-mode-linux guest): abort with the iteration. */
#define EXPECT(c)                                                                               \
    do {                                                                                        \
        if (!(c)) {                                                                             \
            ck_abort_msg("iteration %d: %s", k, #c);                                            \
        }                                                                                       \
    } while (0)
#define EXPECT_EQ(a, b) EXPECT((long long)(a) == (long long)(b))

static void expect_bytes(const marv_can_frame *f, uint32_t id, uint8_t len, const uint8_t *want)
{
    unsigned i;
    ck_assert_uint_eq(f->id, id);
    ck_assert_uint_eq(f->len, len);
    for (i = 0u; i < len; ++i) {
        ck_assert_msg(f->data[i] == want[i], "byte %u: got 0x%02X want 0x%02X", i,
                      (unsigned)f->data[i], (unsigned)want[i]);
    }
}

/* ------------------------------------------------------------------------------ CRC */
START_TEST(test_crc_check_value)
{
    const uint8_t s[] = "123456789";
    ck_assert_uint_eq(marv_crc8_j1850(s, 9u), 0x4Bu); /* CRC-8/SAE-J1850 catalogue "check" */
    ck_assert_uint_eq(marv_crc8_j1850(NULL, 0u), 0x00u); /* init 0xFF ^ xorout 0xFF */
}
END_TEST

/* The table-driven CRC against the definition, shifted bit by bit (written here, MSB first,
 * polynomial 0x1D, init 0xFF, xorout 0xFF), on every single byte and on random messages. */
static uint8_t crc_bitwise(const uint8_t *d, size_t n)
{
    unsigned crc = 0xFFu, b;
    size_t i;
    for (i = 0u; i < n; ++i) {
        crc ^= d[i];
        for (b = 0u; b < 8u; ++b) {
            crc = (crc & 0x80u) ? ((crc << 1) ^ 0x1Du) & 0xFFu : (crc << 1) & 0xFFu;
        }
    }
    return (uint8_t)(crc ^ 0xFFu);
}

START_TEST(test_crc_table_matches_definition)
{
    uint8_t msg[16];
    int k, v;
    for (v = 0; v < 256; ++v) {
        msg[0] = (uint8_t)v;
        ck_assert_uint_eq(marv_crc8_j1850(msg, 1u), crc_bitwise(msg, 1u));
    }
    rng_state = 0x5EEDu;
    for (k = 0; k < 5000; ++k) {
        const size_t n = (size_t)(rnd() % 16u);
        size_t i;
        for (i = 0u; i < n; ++i) {
            msg[i] = (uint8_t)rnd();
        }
        EXPECT_EQ(marv_crc8_j1850(msg, n), crc_bitwise(msg, n));
    }
}
END_TEST

START_TEST(test_crc_residue)
{
    /* Catalogue residue 0xC4 (register before the final XOR) for a message followed by its
     * CRC: the CRC over message||crc is 0xC4 ^ 0xFF = 0x3B, for any message. */
    uint8_t buf[17];
    int k;
    memcpy(buf, "123456789", 9u);
    buf[9] = 0x4Bu;
    ck_assert_uint_eq(marv_crc8_j1850(buf, 10u), 0x3Bu);
    rng_state = 12345u;
    for (k = 0; k < 200; ++k) {
        const size_t n = (size_t)(rnd() % 16u);
        size_t i;
        for (i = 0u; i < n; ++i) {
            buf[i] = (uint8_t)rnd();
        }
        buf[n] = marv_crc8_j1850(buf, n);
        ck_assert_uint_eq(marv_crc8_j1850(buf, n + 1u), 0x3Bu);
    }
}
END_TEST

START_TEST(test_crc_autosar_vectors)
{
    /* AUTOSAR SWS CRC Library, "8-bit SAE J1850 CRC Calculation" examples. */
    static const uint8_t v1[] = {0x00, 0x00, 0x00, 0x00};
    static const uint8_t v2[] = {0xF2, 0x01, 0x83};
    static const uint8_t v3[] = {0x0F, 0xAA, 0x00, 0x55};
    static const uint8_t v4[] = {0x00, 0xFF, 0x55, 0x11};
    static const uint8_t v5[] = {0x33, 0x22, 0x55, 0xAA, 0xBB, 0xCC, 0xDD, 0xEE, 0xFF};
    static const uint8_t v6[] = {0x92, 0x6B, 0x55};
    static const uint8_t v7[] = {0xFF, 0xFF, 0xFF, 0xFF};
    ck_assert_uint_eq(marv_crc8_j1850(v1, sizeof v1), 0x59u);
    ck_assert_uint_eq(marv_crc8_j1850(v2, sizeof v2), 0x37u);
    ck_assert_uint_eq(marv_crc8_j1850(v3, sizeof v3), 0x79u);
    ck_assert_uint_eq(marv_crc8_j1850(v4, sizeof v4), 0xB8u);
    ck_assert_uint_eq(marv_crc8_j1850(v5, sizeof v5), 0xCBu);
    ck_assert_uint_eq(marv_crc8_j1850(v6, sizeof v6), 0x8Cu);
    ck_assert_uint_eq(marv_crc8_j1850(v7, sizeof v7), 0x74u);
}
END_TEST

START_TEST(test_frame_crc_includes_id)
{
    const uint8_t d[7] = {1, 2, 3, 4, 5, 6, 7};
    const uint8_t buf[9] = {0x01, 0x00, 1, 2, 3, 4, 5, 6, 7}; /* data ID of 0x100 */
    const uint8_t buf2[9] = {0x07, 0x02, 1, 2, 3, 4, 5, 6, 7}; /* 0x702 */
    ck_assert_uint_eq(marv_proto_frame_crc(0x100u, d), marv_crc8_j1850(buf, 9u));
    ck_assert_uint_eq(marv_proto_frame_crc(0x702u, d), marv_crc8_j1850(buf2, 9u));
    ck_assert_uint_ne(marv_proto_frame_crc(0x100u, d), marv_proto_frame_crc(0x110u, d));
}
END_TEST

START_TEST(test_counter_next)
{
    ck_assert_uint_eq(marv_proto_counter_next(0u), 1u);
    ck_assert_uint_eq(marv_proto_counter_next(14u), 15u);
    ck_assert_uint_eq(marv_proto_counter_next(15u), 0u);
    ck_assert_uint_eq(marv_proto_counter_next(255u), 0u);
}
END_TEST

/* ------------------------------------------------------------------------------ table */
START_TEST(test_frame_table)
{
    size_t i, j;
    const size_t n = marv_proto_frame_count();
    ck_assert_uint_eq(n, 9u);
    ck_assert_ptr_null(marv_proto_frame_info_at(n));
    for (i = 0u; i < n; ++i) {
        const marv_proto_frame_info *fi = marv_proto_frame_info_at(i);
        ck_assert_ptr_nonnull(fi);
        ck_assert_uint_le(fi->id, 0x7FFu);
        ck_assert_ptr_eq(marv_proto_frame_info_find(fi->id), fi);
        ck_assert_uint_ge(fi->max_delta, 1u);
        ck_assert_uint_le(fi->max_delta, 7u);
        for (j = i + 1u; j < n; ++j) {
            ck_assert_uint_ne(fi->id, marv_proto_frame_info_at(j)->id);
        }
    }
    ck_assert_ptr_null(marv_proto_frame_info_find(0x555u));
    /* the STOP frame has the highest priority (lowest identifier) */
    for (i = 0u; i < n; ++i) {
        ck_assert_uint_ge(marv_proto_frame_info_at(i)->id, MARV_PROTO_ID_STOP);
    }
    ck_assert_uint_eq(marv_proto_frame_info_find(MARV_PROTO_ID_WHEEL_CMD)->period_ms, 100u);
    ck_assert_uint_le(marv_proto_frame_info_find(MARV_PROTO_ID_WHEEL_ODOM)->period_ms, 20u);
    ck_assert_uint_le(marv_proto_frame_info_find(MARV_PROTO_ID_HITCH)->period_ms, 20u);
    ck_assert_uint_eq(marv_proto_frame_info_find(MARV_PROTO_ID_WHEEL_CMD)->timeout_ms, 300u);
}
END_TEST

/* ------------------------------------------------------------------------------ golden frames */
START_TEST(test_golden_stop)
{
    marv_can_frame f;
    marv_msg_stop m = {1u}, out = {0u};
    const uint8_t want[1] = {0x01};
    ck_assert_int_eq(marv_proto_pack_stop(&m, &f), MARV_OK);
    expect_bytes(&f, 0x010u, 1u, want);
    m.request = 0xA5u; /* any non-zero request is sent as 1 */
    ck_assert_int_eq(marv_proto_pack_stop(&m, &f), MARV_OK);
    expect_bytes(&f, 0x010u, 1u, want);
    /* what `cansend vcan0 010#01` puts on the bus */
    ck_assert_int_eq(marv_proto_unpack_stop(&f, &out), MARV_OK);
    ck_assert_uint_eq(out.request, 1u);
}
END_TEST

START_TEST(test_golden_wheel_cmd)
{
    marv_can_frame f;
    const marv_msg_wheel_cmd m = {1000, -1000, 1u, 5u};
    /* 1000 = 0x03E8, -1000 = 0xFC18 (LE), enable bit 32, counter 5 in bits 52..55 */
    const uint8_t want[8] = {0xE8, 0x03, 0x18, 0xFC, 0x01, 0x00, 0x50, 0xC5};
    ck_assert_int_eq(marv_proto_pack_wheel_cmd(&m, &f), MARV_OK);
    expect_bytes(&f, 0x100u, 8u, want);
}
END_TEST

START_TEST(test_golden_wheel_odom)
{
    marv_can_frame f;
    const marv_msg_wheel_odom m = {0x12123456u, 0xABCDEFu, 1u, 0u, 1u, 0u, 10u};
    /* only the low 24 bits of the ticks go out; status bits 48 (enabled) and 50 (estop) */
    const uint8_t want[8] = {0x56, 0x34, 0x12, 0xEF, 0xCD, 0xAB, 0xA5, 0x6B};
    ck_assert_int_eq(marv_proto_pack_wheel_odom(&m, &f), MARV_OK);
    expect_bytes(&f, 0x110u, 8u, want);
}
END_TEST

START_TEST(test_golden_hitch)
{
    marv_can_frame f;
    const marv_msg_hitch m = {{0x123u, 0x456u, 0x789u, 0xABCu}, 0x0Au, 3u};
    /* 12-bit fields at 0, 12, 24, 36; valid bits 48..51 = 1010b; counter 3 */
    const uint8_t want[8] = {0x23, 0x61, 0x45, 0x89, 0xC7, 0xAB, 0x3A, 0x74};
    ck_assert_int_eq(marv_proto_pack_hitch(&m, &f), MARV_OK);
    expect_bytes(&f, 0x120u, 8u, want);
}
END_TEST

START_TEST(test_golden_ctrl_status)
{
    marv_can_frame f;
    const marv_msg_ctrl_status1 s1 = {0x41u, -250, 750, 1u, 2u};
    const marv_msg_ctrl_status2 s2 = {-1745, 800, 4000, 3623, 9u};
    const uint8_t want1[8] = {0x41, 0x00, 0x06, 0xFF, 0xEE, 0x02, 0x21, 0x0C};
    /* K1 800 -> 400 = 0x190 at bit 16; ku 4000 -> 2000 = 0x7D0 at 28; kw 3623 -> 1812 (half
     * up) = 0x714 at 40 */
    const uint8_t want2[8] = {0x2F, 0xF9, 0x90, 0x01, 0x7D, 0x14, 0x97, 0x83};
    ck_assert_int_eq(marv_proto_pack_ctrl_status1(&s1, &f), MARV_OK);
    expect_bytes(&f, 0x300u, 8u, want1);
    ck_assert_int_eq(marv_proto_pack_ctrl_status2(&s2, &f), MARV_OK);
    expect_bytes(&f, 0x301u, 8u, want2);
}
END_TEST

START_TEST(test_golden_heartbeat)
{
    marv_can_frame f;
    const marv_msg_heartbeat m = {2u, 1u, 0x01020304u, 15u};
    const uint8_t want[8] = {0x02, 0x01, 0x04, 0x03, 0x02, 0x01, 0xF0, 0x27};
    ck_assert_int_eq(marv_proto_pack_heartbeat(&m, &f), MARV_OK);
    expect_bytes(&f, 0x702u, 8u, want);
}
END_TEST

/* ------------------------------------------------------------------------------ round trips */
START_TEST(test_roundtrip_random)
{
    int k;
    marv_can_frame f;
    rng_state = 0xC0FFEEu;
    for (k = 0; k < 20000; ++k) {
        marv_msg_wheel_cmd c = {rnd_range(-32768, 32767), rnd_range(-32768, 32767),
                                (uint8_t)(rnd() & 1u), (uint8_t)(rnd() & 15u)}, c2;
        marv_msg_wheel_odom o = {rnd() & 0xFFFFFFu, rnd() & 0xFFFFFFu, (uint8_t)(rnd() & 1u),
                                 (uint8_t)(rnd() & 1u), (uint8_t)(rnd() & 1u),
                                 (uint8_t)(rnd() & 1u), (uint8_t)(rnd() & 15u)}, o2;
        marv_msg_hitch h = {{rnd() % 4096u, rnd() % 4096u, rnd() % 4096u, rnd() % 4096u},
                            (uint8_t)(rnd() & 15u), (uint8_t)(rnd() & 15u)}, h2;
        marv_msg_ctrl_status1 s1 = {rnd() & 0xFFFFu, rnd_range(-32768, 32767),
                                    rnd_range(-32768, 32767), (uint8_t)(rnd() & 15u),
                                    (uint8_t)(rnd() & 15u)}, s1b;
        marv_msg_ctrl_status2 s2 = {rnd_range(-32768, 32767), 2 * rnd_range(0, 4095),
                                    2 * rnd_range(0, 4095), 2 * rnd_range(0, 4095),
                                    (uint8_t)(rnd() & 15u)}, s2b;
        marv_msg_heartbeat hb = {(uint8_t)rnd_range(1, 127), (uint8_t)rnd(), rnd(),
                                 (uint8_t)(rnd() & 15u)}, hb2;

        EXPECT_EQ(marv_proto_pack_wheel_cmd(&c, &f), MARV_OK);
        EXPECT_EQ(marv_proto_unpack_wheel_cmd(&f, &c2), MARV_OK);
        EXPECT_EQ(c2.left_mm_s, c.left_mm_s);
        EXPECT_EQ(c2.right_mm_s, c.right_mm_s);
        EXPECT_EQ(c2.enable, c.enable);
        EXPECT_EQ(c2.counter, c.counter);

        EXPECT_EQ(marv_proto_pack_wheel_odom(&o, &f), MARV_OK);
        EXPECT_EQ(marv_proto_unpack_wheel_odom(&f, &o2), MARV_OK);
        EXPECT_EQ(o2.left_ticks, o.left_ticks);
        EXPECT_EQ(o2.right_ticks, o.right_ticks);
        EXPECT_EQ(o2.drive_enabled, o.drive_enabled);
        EXPECT_EQ(o2.cmd_timeout, o.cmd_timeout);
        EXPECT_EQ(o2.estop, o.estop);
        EXPECT_EQ(o2.drive_fault, o.drive_fault);
        EXPECT_EQ(o2.counter, o.counter);

        EXPECT_EQ(marv_proto_pack_hitch(&h, &f), MARV_OK);
        EXPECT_EQ(marv_proto_unpack_hitch(&f, &h2), MARV_OK);
        EXPECT(memcmp(h2.count, h.count, sizeof h.count) == 0);
        EXPECT_EQ(h2.valid, h.valid);
        EXPECT_EQ(h2.counter, h.counter);

        EXPECT_EQ(marv_proto_pack_ctrl_status1(&s1, &f), MARV_OK);
        EXPECT_EQ(marv_proto_unpack_ctrl_status1(&f, &s1b), MARV_OK);
        EXPECT_EQ(s1b.faults, s1.faults);
        EXPECT_EQ(s1b.cross_track_mm, s1.cross_track_mm);
        EXPECT_EQ(s1b.u0ref_mm_s, s1.u0ref_mm_s);
        EXPECT_EQ(s1b.mode, s1.mode);
        EXPECT_EQ(s1b.counter, s1.counter);

        EXPECT_EQ(marv_proto_pack_ctrl_status2(&s2, &f), MARV_OK);
        EXPECT_EQ(marv_proto_unpack_ctrl_status2(&f, &s2b), MARV_OK);
        EXPECT_EQ(s2b.w0ref_mrad_s, s2.w0ref_mrad_s);
        EXPECT_EQ(s2b.k1_milli, s2.k1_milli);
        EXPECT_EQ(s2b.ku_milli, s2.ku_milli);
        EXPECT_EQ(s2b.kw_milli, s2.kw_milli);
        EXPECT_EQ(s2b.counter, s2.counter);

        EXPECT_EQ(marv_proto_pack_heartbeat(&hb, &f), MARV_OK);
        EXPECT_EQ(f.id, 0x700u + hb.node_id);
        EXPECT_EQ(marv_proto_unpack_heartbeat(&f, &hb2), MARV_OK);
        EXPECT_EQ(hb2.node_id, hb.node_id);
        EXPECT_EQ(hb2.state, hb.state);
        EXPECT_EQ(hb2.uptime_ms, hb.uptime_ms);
        EXPECT_EQ(hb2.counter, hb.counter);
    }
}
END_TEST

/* Random 8-byte payloads: unpack then pack reproduces every defined bit (reserved bits are
 * dropped), for every frame whose CRC is made valid. */
START_TEST(test_unpack_pack_random_payloads)
{
    int k;
    rng_state = 777u;
    for (k = 0; k < 5000; ++k) {
        marv_can_frame f, g;
        marv_msg_wheel_cmd c;
        marv_msg_hitch h;
        marv_msg_wheel_odom o;
        unsigned i;
        f.len = 8u;
        for (i = 0u; i < 8u; ++i) {
            f.data[i] = (uint8_t)rnd();
        }
        f.id = MARV_PROTO_ID_WHEEL_CMD;
        f.data[7] = marv_proto_frame_crc(f.id, f.data);
        EXPECT_EQ(marv_proto_unpack_wheel_cmd(&f, &c), MARV_OK);
        EXPECT_EQ(marv_proto_pack_wheel_cmd(&c, &g), MARV_OK);
        EXPECT(memcmp(g.data, f.data, 4u) == 0);                            /* speeds */
        EXPECT_EQ(g.data[4], f.data[4] & 0x01u);                 /* enable, reserved 0 */
        EXPECT_EQ(g.data[6], f.data[6] & 0xF0u);                 /* counter only */
        f.id = MARV_PROTO_ID_HITCH;
        f.data[7] = marv_proto_frame_crc(f.id, f.data);
        EXPECT_EQ(marv_proto_unpack_hitch(&f, &h), MARV_OK);
        EXPECT_EQ(marv_proto_pack_hitch(&h, &g), MARV_OK);
        EXPECT(memcmp(g.data, f.data, 8u) == 0); /* every bit of HITCH is defined */
        f.id = MARV_PROTO_ID_WHEEL_ODOM;
        f.data[7] = marv_proto_frame_crc(f.id, f.data);
        EXPECT_EQ(marv_proto_unpack_wheel_odom(&f, &o), MARV_OK);
        EXPECT_EQ(marv_proto_pack_wheel_odom(&o, &g), MARV_OK);
        EXPECT(memcmp(g.data, f.data, 8u) == 0);
    }
}
END_TEST

/* ------------------------------------------------------------------------------ saturation */
static marv_msg_wheel_cmd cmd_rt(int32_t l, int32_t r)
{
    marv_can_frame f;
    marv_msg_wheel_cmd m = {l, r, 1u, 0u}, out;
    ck_assert_int_eq(marv_proto_pack_wheel_cmd(&m, &f), MARV_OK);
    ck_assert_int_eq(marv_proto_unpack_wheel_cmd(&f, &out), MARV_OK);
    return out;
}

START_TEST(test_saturation_speeds)
{
    marv_msg_wheel_cmd o;
    o = cmd_rt(32767, -32768);
    ck_assert_int_eq(o.left_mm_s, 32767);
    ck_assert_int_eq(o.right_mm_s, -32768);
    o = cmd_rt(32768, -32769);
    ck_assert_int_eq(o.left_mm_s, 32767);
    ck_assert_int_eq(o.right_mm_s, -32768);
    o = cmd_rt(INT32_MAX, INT32_MIN);
    ck_assert_int_eq(o.left_mm_s, 32767);
    ck_assert_int_eq(o.right_mm_s, -32768);
    o = cmd_rt(0, -1);
    ck_assert_int_eq(o.left_mm_s, 0);
    ck_assert_int_eq(o.right_mm_s, -1);
}
END_TEST

START_TEST(test_saturation_status)
{
    marv_can_frame f;
    marv_msg_ctrl_status1 s1 = {0xFFFFFFFFu, INT32_MIN, INT32_MAX, 255u, 17u}, o1;
    marv_msg_ctrl_status2 s2 = {40000, -5, 8191, INT32_MAX, 3u}, o2;
    ck_assert_int_eq(marv_proto_pack_ctrl_status1(&s1, &f), MARV_OK);
    ck_assert_int_eq(marv_proto_unpack_ctrl_status1(&f, &o1), MARV_OK);
    ck_assert_uint_eq(o1.faults, 0xFFFFu);
    ck_assert_int_eq(o1.cross_track_mm, -32768);
    ck_assert_int_eq(o1.u0ref_mm_s, 32767);
    ck_assert_uint_eq(o1.mode, 15u);
    ck_assert_uint_eq(o1.counter, 1u); /* 17 mod 16 */
    s1.faults = 0x00010000u;            /* a bit above 15 shows as bit 15 */
    ck_assert_int_eq(marv_proto_pack_ctrl_status1(&s1, &f), MARV_OK);
    ck_assert_int_eq(marv_proto_unpack_ctrl_status1(&f, &o1), MARV_OK);
    ck_assert_uint_eq(o1.faults, MARV_PROTO_FAULT_OTHER);
    s1.faults = 0x7FFFu;
    s1.mode = 4u;
    ck_assert_int_eq(marv_proto_pack_ctrl_status1(&s1, &f), MARV_OK);
    ck_assert_int_eq(marv_proto_unpack_ctrl_status1(&f, &o1), MARV_OK);
    ck_assert_uint_eq(o1.faults, 0x7FFFu);
    ck_assert_uint_eq(o1.mode, 4u);

    ck_assert_int_eq(marv_proto_pack_ctrl_status2(&s2, &f), MARV_OK);
    ck_assert_int_eq(marv_proto_unpack_ctrl_status2(&f, &o2), MARV_OK);
    ck_assert_int_eq(o2.w0ref_mrad_s, 32767);
    ck_assert_int_eq(o2.k1_milli, 0);
    ck_assert_int_eq(o2.ku_milli, MARV_PROTO_GAIN_MILLI_MAX);
    ck_assert_int_eq(o2.kw_milli, MARV_PROTO_GAIN_MILLI_MAX);
    {
        /* gain quantisation: steps of 2 milli, rounded half up */
        static const int32_t in[] = {INT32_MIN, 0, 1, 2, 3, 799, 800, 801, 8189, 8190, 8192};
        static const int32_t out[] = {0, 0, 2, 2, 4, 800, 800, 802, 8190, 8190, 8190};
        unsigned i;
        for (i = 0u; i < sizeof in / sizeof in[0]; ++i) {
            s2.k1_milli = in[i];
            ck_assert_int_eq(marv_proto_pack_ctrl_status2(&s2, &f), MARV_OK);
            ck_assert_int_eq(marv_proto_unpack_ctrl_status2(&f, &o2), MARV_OK);
            ck_assert_int_eq(o2.k1_milli, out[i]);
        }
    }
}
END_TEST

START_TEST(test_saturation_sensors)
{
    marv_can_frame f;
    marv_msg_hitch h = {{4095u, 4096u, UINT32_MAX, 0u}, 0xFFu, 0xFFu}, h2;
    marv_msg_wheel_odom o = {0xFFFFFFFFu, 0x01000000u, 7u, 0u, 0u, 200u, 16u}, o2;
    ck_assert_int_eq(marv_proto_pack_hitch(&h, &f), MARV_OK);
    ck_assert_int_eq(marv_proto_unpack_hitch(&f, &h2), MARV_OK);
    ck_assert_uint_eq(h2.count[0], 4095u);
    ck_assert_uint_eq(h2.count[1], 4095u);
    ck_assert_uint_eq(h2.count[2], 4095u);
    ck_assert_uint_eq(h2.count[3], 0u);
    ck_assert_uint_eq(h2.valid, 0x0Fu);
    ck_assert_uint_eq(h2.counter, 15u);
    /* ticks wrap (modular counters), they do not saturate */
    ck_assert_int_eq(marv_proto_pack_wheel_odom(&o, &f), MARV_OK);
    ck_assert_int_eq(marv_proto_unpack_wheel_odom(&f, &o2), MARV_OK);
    ck_assert_uint_eq(o2.left_ticks, 0xFFFFFFu);
    ck_assert_uint_eq(o2.right_ticks, 0u);
    ck_assert_uint_eq(o2.drive_enabled, 1u);
    ck_assert_uint_eq(o2.drive_fault, 1u);
    ck_assert_uint_eq(o2.counter, 0u);
}
END_TEST

START_TEST(test_heartbeat_node_range)
{
    marv_can_frame f;
    marv_msg_heartbeat m = {0u, 1u, 5u, 0u}, out;
    ck_assert_int_eq(marv_proto_pack_heartbeat(&m, &f), MARV_E_RANGE);
    m.node_id = 128u;
    ck_assert_int_eq(marv_proto_pack_heartbeat(&m, &f), MARV_E_RANGE);
    m.node_id = 127u;
    ck_assert_int_eq(marv_proto_pack_heartbeat(&m, &f), MARV_OK);
    ck_assert_uint_eq(f.id, 0x77Fu);
    ck_assert_int_eq(marv_proto_unpack_heartbeat(&f, &out), MARV_OK);
    /* NodeId byte must match the identifier */
    f.id = 0x701u;
    f.data[7] = marv_proto_frame_crc(f.id, f.data);
    ck_assert_int_eq(marv_proto_unpack_heartbeat(&f, &out), MARV_PROTO_E_ID);
    f.id = 0x700u;
    ck_assert_int_eq(marv_proto_unpack_heartbeat(&f, &out), MARV_PROTO_E_ID);
    f.id = 0x780u;
    ck_assert_int_eq(marv_proto_unpack_heartbeat(&f, &out), MARV_PROTO_E_ID);
}
END_TEST

/* ------------------------------------------------------------------------------ rejections */
START_TEST(test_unpack_rejects)
{
    marv_can_frame f, g;
    const marv_msg_wheel_cmd m = {123, -456, 1u, 7u};
    marv_msg_wheel_cmd out;
    marv_msg_wheel_odom odom;
    marv_msg_stop stop;
    unsigned byte, bit, len;
    ck_assert_int_eq(marv_proto_pack_wheel_cmd(&m, &f), MARV_OK);

    /* every single-bit error of the 8 bytes is detected */
    for (byte = 0u; byte < 8u; ++byte) {
        for (bit = 0u; bit < 8u; ++bit) {
            g = f;
            g.data[byte] = (uint8_t)(g.data[byte] ^ (1u << bit));
            memset(&out, 0xAB, sizeof out);
            ck_assert_int_eq(marv_proto_unpack_wheel_cmd(&g, &out), MARV_PROTO_E_CRC);
            ck_assert_int_eq(out.left_mm_s, (int32_t)0xABABABABu); /* untouched */
        }
    }
    /* every wrong length, including impossible DLCs */
    for (len = 0u; len < 256u; ++len) {
        if (len == 8u) {
            continue;
        }
        g = f;
        g.len = (uint8_t)len;
        ck_assert_int_eq(marv_proto_unpack_wheel_cmd(&g, &out), MARV_PROTO_E_LEN);
    }
    /* wrong identifier for the unpacker */
    ck_assert_int_eq(marv_proto_unpack_wheel_odom(&f, &odom), MARV_PROTO_E_ID);
    /* the same bytes under another identifier fail the CRC (data ID) */
    g = f;
    g.id = MARV_PROTO_ID_WHEEL_ODOM;
    ck_assert_int_eq(marv_proto_unpack_wheel_odom(&g, &odom), MARV_PROTO_E_CRC);
    /* NULLs */
    ck_assert_int_eq(marv_proto_unpack_wheel_cmd(NULL, &out), MARV_E_NULL);
    ck_assert_int_eq(marv_proto_unpack_wheel_cmd(&f, NULL), MARV_E_NULL);
    ck_assert_int_eq(marv_proto_pack_wheel_cmd(NULL, &g), MARV_E_NULL);
    ck_assert_int_eq(marv_proto_pack_wheel_cmd(&m, NULL), MARV_E_NULL);
    ck_assert_int_eq(marv_proto_pack_hitch(NULL, &g), MARV_E_NULL);
    ck_assert_int_eq(marv_proto_pack_heartbeat(NULL, &g), MARV_E_NULL);
    /* STOP: DLC 1..8 accepted, 0 and > 8 rejected */
    memset(&g, 0, sizeof g);
    g.id = MARV_PROTO_ID_STOP;
    g.data[0] = 1u;
    for (len = 0u; len < 16u; ++len) {
        g.len = (uint8_t)len;
        ck_assert_int_eq(marv_proto_unpack_stop(&g, &stop),
                         (len >= 1u && len <= 8u) ? MARV_OK : MARV_PROTO_E_LEN);
    }
    g.id = 0x011u;
    g.len = 1u;
    ck_assert_int_eq(marv_proto_unpack_stop(&g, &stop), MARV_PROTO_E_ID);
}
END_TEST

/* Any input: random identifiers (marv and others), any DLC 0..255, random bytes (half of
 * them with a valid CRC) through every unpacker and a checker: only documented results.
 * (Run under -fsanitize=undefined this also shows there is no undefined behaviour.) */
START_TEST(test_any_input_is_safe)
{
    int k;
    marv_proto_checker chk[9];
    size_t i;
    rng_state = 4242u;
    for (i = 0u; i < marv_proto_frame_count(); ++i) {
        ck_assert_int_eq(
            marv_proto_checker_init_default(&chk[i], marv_proto_frame_info_at(i)->id), MARV_OK);
    }
    for (k = 0; k < 20000; ++k) {
        marv_can_frame f;
        unsigned b;
        int rc;
        union {
            marv_msg_stop s;
            marv_msg_wheel_cmd c;
            marv_msg_wheel_odom o;
            marv_msg_hitch h;
            marv_msg_ctrl_status1 s1;
            marv_msg_ctrl_status2 s2;
            marv_msg_heartbeat hb;
        } u;
        const size_t which = (size_t)(rnd() % marv_proto_frame_count());
        f.id = (rnd() & 3u) ? marv_proto_frame_info_at(which)->id : (rnd() & 0x1FFFFFFFu);
        f.len = (uint8_t)((rnd() & 1u) ? 8u : rnd());
        for (b = 0u; b < 8u; ++b) {
            f.data[b] = (uint8_t)rnd();
        }
        if (rnd() & 1u) {
            f.data[7] = marv_proto_frame_crc(f.id, f.data);
        }
#define OKSET(r) EXPECT((r) == MARV_OK || (r) == MARV_PROTO_E_ID || (r) == MARV_PROTO_E_LEN || \
                        (r) == MARV_PROTO_E_CRC)
        rc = marv_proto_unpack_stop(&f, &u.s);
        OKSET(rc);
        rc = marv_proto_unpack_wheel_cmd(&f, &u.c);
        OKSET(rc);
        rc = marv_proto_unpack_wheel_odom(&f, &u.o);
        OKSET(rc);
        rc = marv_proto_unpack_hitch(&f, &u.h);
        OKSET(rc);
        if (rc == MARV_OK) {
            EXPECT(u.h.count[0] <= 4095u && u.h.count[3] <= 4095u && u.h.valid <= 15u);
        }
        rc = marv_proto_unpack_ctrl_status1(&f, &u.s1);
        OKSET(rc);
        rc = marv_proto_unpack_ctrl_status2(&f, &u.s2);
        OKSET(rc);
        if (rc == MARV_OK) {
            EXPECT(u.s2.k1_milli >= 0 && u.s2.k1_milli <= MARV_PROTO_GAIN_MILLI_MAX);
        }
        rc = marv_proto_unpack_heartbeat(&f, &u.hb);
        OKSET(rc);
#undef OKSET
        rc = marv_proto_checker_check(&chk[which], &f, (uint32_t)k * 7u);
        EXPECT(rc == MARV_OK || (rc <= MARV_PROTO_E_ID && rc >= MARV_PROTO_E_JUMP));
    }
    for (i = 0u; i < marv_proto_frame_count(); ++i) {
        const marv_proto_rx_stats *st = &chk[i].stats;
        const uint32_t total = st->accepted + st->bad_id + st->bad_len + st->bad_crc +
                               st->repeated + st->stale + st->jump;
        ck_assert_uint_gt(total, 0u);
        ck_assert_uint_gt(st->bad_id, 0u);
    }
}
END_TEST

/* ------------------------------------------------------------------------------ checker */
static marv_can_frame cmd_frame(uint8_t counter)
{
    marv_can_frame f;
    const marv_msg_wheel_cmd m = {100, 100, 1u, counter};
    ck_assert_int_eq(marv_proto_pack_wheel_cmd(&m, &f), MARV_OK);
    return f;
}

START_TEST(test_checker_counts_each_reason)
{
    marv_proto_checker c;
    marv_can_frame f;
    uint32_t t = 1000u;
    ck_assert_int_eq(marv_proto_checker_init(&c, MARV_PROTO_ID_WHEEL_CMD, 3u, 300u), MARV_OK);
    f = cmd_frame(0u);
    ck_assert_int_eq(marv_proto_checker_check(&c, &f, t), MARV_OK); /* first: resync */
    f = cmd_frame(1u);
    ck_assert_int_eq(marv_proto_checker_check(&c, &f, t += 100u), MARV_OK);
    f = cmd_frame(2u);
    ck_assert_int_eq(marv_proto_checker_check(&c, &f, t += 100u), MARV_OK);
    /* repeated */
    ck_assert_int_eq(marv_proto_checker_check(&c, &f, t += 10u), MARV_PROTO_E_REPEATED);
    /* stale (behind) */
    f = cmd_frame(1u);
    ck_assert_int_eq(marv_proto_checker_check(&c, &f, t += 10u), MARV_PROTO_E_STALE);
    /* jump: 2 -> 6 with max_delta 3 */
    f = cmd_frame(6u);
    ck_assert_int_eq(marv_proto_checker_check(&c, &f, t += 10u), MARV_PROTO_E_JUMP);
    /* bad CRC */
    f = cmd_frame(3u);
    f.data[0] ^= 0x01u;
    ck_assert_int_eq(marv_proto_checker_check(&c, &f, t += 10u), MARV_PROTO_E_CRC);
    /* wrong length */
    f = cmd_frame(3u);
    f.len = 7u;
    ck_assert_int_eq(marv_proto_checker_check(&c, &f, t += 10u), MARV_PROTO_E_LEN);
    /* wrong identifier */
    f = cmd_frame(3u);
    f.id = MARV_PROTO_ID_HITCH;
    ck_assert_int_eq(marv_proto_checker_check(&c, &f, t += 10u), MARV_PROTO_E_ID);
    /* rejected frames did not move the reference: 3 is still the next one */
    f = cmd_frame(3u);
    ck_assert_int_eq(marv_proto_checker_check(&c, &f, t += 10u), MARV_OK);
    ck_assert_int_eq(marv_proto_checker_check(NULL, &f, t), MARV_E_NULL);
    ck_assert_int_eq(marv_proto_checker_check(&c, NULL, t), MARV_E_NULL);

    ck_assert_uint_eq(c.stats.accepted, 4u);
    ck_assert_uint_eq(c.stats.resyncs, 1u);
    ck_assert_uint_eq(c.stats.repeated, 1u);
    ck_assert_uint_eq(c.stats.stale, 1u);
    ck_assert_uint_eq(c.stats.jump, 1u);
    ck_assert_uint_eq(c.stats.bad_crc, 1u);
    ck_assert_uint_eq(c.stats.bad_len, 1u);
    ck_assert_uint_eq(c.stats.bad_id, 1u);
}
END_TEST

START_TEST(test_checker_counter_boundaries)
{
    marv_proto_checker c;
    marv_can_frame f;
    uint32_t t = 0u;
    unsigned d;
    /* every step d from a fixed last counter 14: 1..max_delta ok, up to 7 jump, 8..15 stale */
    for (d = 0u; d < 16u; ++d) {
        int want;
        ck_assert_int_eq(marv_proto_checker_init(&c, MARV_PROTO_ID_HITCH, 5u, 100u), MARV_OK);
        f.id = MARV_PROTO_ID_HITCH;
        {
            const marv_msg_hitch h = {{1u, 2u, 3u, 4u}, 3u, 14u};
            ck_assert_int_eq(marv_proto_pack_hitch(&h, &f), MARV_OK);
        }
        ck_assert_int_eq(marv_proto_checker_check(&c, &f, t), MARV_OK);
        {
            const marv_msg_hitch h = {{1u, 2u, 3u, 4u}, 3u, (uint8_t)((14u + d) & 15u)};
            ck_assert_int_eq(marv_proto_pack_hitch(&h, &f), MARV_OK);
        }
        want = (d == 0u) ? MARV_PROTO_E_REPEATED
               : (d <= 5u) ? MARV_OK
               : (d < 8u)  ? MARV_PROTO_E_JUMP
                           : MARV_PROTO_E_STALE;
        ck_assert_int_eq(marv_proto_checker_check(&c, &f, t + 20u), want);
    }
    /* wrap 15 -> 0 is a normal step */
    ck_assert_int_eq(marv_proto_checker_init(&c, MARV_PROTO_ID_WHEEL_CMD, 1u, 300u), MARV_OK);
    f = cmd_frame(15u);
    ck_assert_int_eq(marv_proto_checker_check(&c, &f, 0u), MARV_OK);
    f = cmd_frame(0u);
    ck_assert_int_eq(marv_proto_checker_check(&c, &f, 100u), MARV_OK);
    f = cmd_frame(2u); /* max_delta 1: one lost frame is already a jump */
    ck_assert_int_eq(marv_proto_checker_check(&c, &f, 200u), MARV_PROTO_E_JUMP);
}
END_TEST

START_TEST(test_checker_counts_missed_frames)
{
    /* max_delta 5, one frame every 20 ms (never a 100-ms timeout): accepted steps of 2, 4, 2,
     * 5 and 2 (the last across the wrap 15 -> 1) skip 1 + 3 + 1 + 4 + 1 frames; a repeated, a
     * stale and two jumping frames are rejections and leave the count alone */
    static const uint8_t seq[] = {0u, 1u, 3u, 4u, 4u, 2u, 8u, 15u, 10u, 0u, 15u, 1u};
    static const int want[] = {MARV_OK, MARV_OK, MARV_OK, MARV_OK,
                               MARV_PROTO_E_REPEATED, MARV_PROTO_E_STALE, MARV_OK,
                               MARV_PROTO_E_JUMP, MARV_OK, MARV_PROTO_E_JUMP, MARV_OK, MARV_OK};
    marv_proto_checker c;
    marv_can_frame f;
    size_t i;
    ck_assert_int_eq(marv_proto_checker_init(&c, MARV_PROTO_ID_HITCH, 5u, 100u), MARV_OK);
    for (i = 0; i < sizeof(seq); ++i) {
        const marv_msg_hitch h = {{1u, 2u, 3u, 4u}, 3u, seq[i]};
        ck_assert_int_eq(marv_proto_pack_hitch(&h, &f), MARV_OK);
        ck_assert_int_eq(marv_proto_checker_check(&c, &f, (uint32_t)(20u * i)), want[i]);
    }
    ck_assert_uint_eq(c.stats.accepted, 8u);
    ck_assert_uint_eq(c.stats.missed, 1u + 3u + 1u + 4u + 1u);
    ck_assert_uint_eq(c.stats.repeated, 1u);
    ck_assert_uint_eq(c.stats.stale, 1u);
    ck_assert_uint_eq(c.stats.jump, 2u);
    ck_assert_uint_eq(c.stats.resyncs, 1u);
}
END_TEST

START_TEST(test_checker_timeout_resync)
{
    marv_proto_checker c;
    marv_can_frame f;
    ck_assert_int_eq(marv_proto_checker_init_default(&c, MARV_PROTO_ID_WHEEL_CMD), MARV_OK);
    ck_assert_uint_eq(c.timeout_ms, 300u);
    ck_assert_uint_eq(c.max_delta, 3u);
    /* clock near wrap, to check modular time differences */
    f = cmd_frame(9u);
    ck_assert_int_eq(marv_proto_checker_check(&c, &f, 0xFFFFFF00u), MARV_OK);
    /* a sender whose counter went back (5 after 9) is stale until timeout_ms after the last
     * accepted frame, then accepted again */
    f = cmd_frame(5u);
    ck_assert_int_eq(marv_proto_checker_check(&c, &f, 0xFFFFFF00u + 100u), MARV_PROTO_E_STALE);
    f = cmd_frame(6u);
    ck_assert_int_eq(marv_proto_checker_check(&c, &f, 0xFFFFFF00u + 299u), MARV_PROTO_E_STALE);
    f = cmd_frame(7u);
    ck_assert_int_eq(marv_proto_checker_check(&c, &f, 0xFFFFFF00u + 300u), MARV_OK);
    f = cmd_frame(8u);
    ck_assert_int_eq(marv_proto_checker_check(&c, &f, 0xFFFFFF00u + 400u), MARV_OK);
    ck_assert_uint_eq(c.stats.resyncs, 2u);
    ck_assert_uint_eq(c.stats.stale, 2u);
    ck_assert_uint_eq(c.stats.accepted, 3u);
    /* a repeated counter after a timeout is accepted (fresh start) */
    ck_assert_int_eq(marv_proto_checker_check(&c, &f, 0xFFFFFF00u + 700u), MARV_OK);
}
END_TEST

START_TEST(test_checker_stop_and_init_errors)
{
    marv_proto_checker c;
    marv_can_frame f;
    const marv_msg_stop s = {1u};
    unsigned len;
    ck_assert_int_eq(marv_proto_checker_init_default(&c, MARV_PROTO_ID_STOP), MARV_OK);
    ck_assert_int_eq(marv_proto_pack_stop(&s, &f), MARV_OK);
    /* no counter: the same STOP is accepted again and again */
    ck_assert_int_eq(marv_proto_checker_check(&c, &f, 0u), MARV_OK);
    ck_assert_int_eq(marv_proto_checker_check(&c, &f, 0u), MARV_OK);
    for (len = 0u; len < 12u; ++len) {
        f.len = (uint8_t)len;
        ck_assert_int_eq(marv_proto_checker_check(&c, &f, 1u),
                         (len >= 1u && len <= 8u) ? MARV_OK : MARV_PROTO_E_LEN);
    }
    ck_assert_uint_eq(c.stats.accepted, 10u);
    ck_assert_uint_eq(c.stats.bad_len, 4u);

    ck_assert_int_eq(marv_proto_checker_init(NULL, MARV_PROTO_ID_STOP, 1u, 1u), MARV_E_NULL);
    ck_assert_int_eq(marv_proto_checker_init(&c, 0x555u, 1u, 1u), MARV_PROTO_E_UNKNOWN_ID);
    ck_assert_int_eq(marv_proto_checker_init_default(&c, 0x555u), MARV_PROTO_E_UNKNOWN_ID);
    ck_assert_int_eq(marv_proto_checker_init(&c, MARV_PROTO_ID_HITCH, 0u, 1u),
                     MARV_PROTO_E_MAX_DELTA);
    ck_assert_int_eq(marv_proto_checker_init(&c, MARV_PROTO_ID_HITCH, 8u, 1u),
                     MARV_PROTO_E_MAX_DELTA);
    ck_assert_int_eq(marv_proto_checker_init(&c, MARV_PROTO_ID_HITCH, 7u, 0u),
                     MARV_PROTO_E_TIMEOUT);
    ck_assert_int_eq(marv_proto_checker_init(&c, MARV_PROTO_ID_HITCH, 7u, 0x80000000u),
                     MARV_PROTO_E_TIMEOUT);
    ck_assert_int_eq(marv_proto_checker_init(&c, MARV_PROTO_ID_HITCH, 7u, 0x7FFFFFFFu), MARV_OK);
}
END_TEST

/* ------------------------------------------------------------------------------ watchdog */
START_TEST(test_watchdog)
{
    marv_cmd_watchdog w;
    ck_assert_int_eq(marv_cmd_watchdog_init(NULL, 300u), MARV_E_NULL);
    ck_assert_int_eq(marv_cmd_watchdog_init(&w, 0u), MARV_PROTO_E_TIMEOUT);
    ck_assert_int_eq(marv_cmd_watchdog_init(&w, 0x80000000u), MARV_PROTO_E_TIMEOUT);
    ck_assert_int_eq(marv_cmd_watchdog_init(&w, MARV_PROTO_CMD_TIMEOUT_MS), MARV_OK);
    ck_assert_int_eq(marv_cmd_watchdog_expired(&w, 0u), 1); /* never fed */
    marv_cmd_watchdog_feed(&w, 1000u);
    ck_assert_int_eq(marv_cmd_watchdog_expired(&w, 1000u), 0);
    ck_assert_int_eq(marv_cmd_watchdog_expired(&w, 1299u), 0);
    ck_assert_int_eq(marv_cmd_watchdog_expired(&w, 990u), 0); /* stamp slightly in the future */
    ck_assert_int_eq(marv_cmd_watchdog_expired(&w, 1300u), 1); /* 300 ms without a command */
    ck_assert_int_eq(marv_cmd_watchdog_expired(&w, 1299u), 1); /* latched */
    ck_assert_int_eq(marv_cmd_watchdog_expired(&w, 1000u + 0x80000100u), 1);
    marv_cmd_watchdog_feed(&w, 1400u);
    ck_assert_int_eq(marv_cmd_watchdog_expired(&w, 1500u), 0);
    /* 10 Hz commands keep it alive, across the 32-bit clock wrap */
    {
        uint32_t t = 0xFFFFFF00u;
        int k;
        for (k = 0; k < 20; ++k, t += 100u) {
            marv_cmd_watchdog_feed(&w, t);
            ck_assert_int_eq(marv_cmd_watchdog_expired(&w, t + 99u), 0);
        }
        t -= 100u;
        ck_assert_int_eq(marv_cmd_watchdog_expired(&w, t + 299u), 0);
        ck_assert_int_eq(marv_cmd_watchdog_expired(&w, t + 300u), 1);
    }
    ck_assert_int_eq(marv_cmd_watchdog_expired(NULL, 0u), 1);
    marv_cmd_watchdog_feed(NULL, 0u); /* no crash */
}
END_TEST

/* ---------------------------------------------------------------- sample times */
static marv_can_frame odom_frame(uint8_t counter)
{
    marv_can_frame f;
    marv_msg_wheel_odom m;
    memset(&m, 0, sizeof m);
    m.counter = (uint8_t)(counter & 15u);
    ck_assert_int_eq(marv_proto_pack_wheel_odom(&m, &f), MARV_OK);
    return f;
}

/* Feeds frames k = 0..n-1 (counter k mod 16) received at rx[k]; stamps into t[k]; checks that
 * no stamp is after its reception. */
static void stamp_all(marv_proto_stamper *st, const uint32_t *rx, uint32_t *t, size_t n)
{
    size_t k;
    for (k = 0; k < n; ++k) {
        const marv_can_frame f = odom_frame((uint8_t)k);
        t[k] = marv_proto_stamper_update(st, &f, rx[k]);
        ck_assert_msg(((rx[k] - t[k]) & 0x80000000u) == 0u, "stamp %u after reception %u",
                      (unsigned)t[k], (unsigned)rx[k]);
    }
}

START_TEST(test_stamper_rebuilds_the_grid_after_a_stall_and_a_burst)
{
    /* the measured pattern (UML guest, WHEEL_ODOM at 50 Hz): a frame 52.8 ms after the one
     * before and the next 0.2 ms later; then 56.5, 0.2, 0.1 ms. Here the true samples are on a
     * 20-ms grid with a 1-ms delay, and a held-back frame comes out with the next ones (never
     * before its own sample) */
    enum { N = 40 };
    uint32_t rx[N], t[N];
    marv_proto_stamper st;
    size_t k;
    for (k = 0; k < N; ++k) {
        rx[k] = 1000u + 20u * (uint32_t)k + 1u;
    }
    rx[10] = rx[11] = rx[9] + 53u;  /* frames 10 and 11 held back, then delivered together */
    rx[16] = rx[17] = rx[18] = rx[15] + 60u;
    ck_assert_int_eq(marv_proto_stamper_init_default(&st, MARV_PROTO_ID_WHEEL_ODOM), MARV_OK);
    ck_assert_uint_eq(st.period_ms, 20u);
    ck_assert_uint_eq(st.max_lag_ms, 280u);
    stamp_all(&st, rx, t, N);
    /* every 100-ms interval (5 frames, the control period) between stamps is within 100 +- 7 ms,
     * where the receive stamps give 73..134 ms */
    for (k = 5; k < N; ++k) {
        const uint32_t dt = t[k] - t[k - 5u], drx = rx[k] - rx[k - 5u];
        ck_assert_msg(dt >= 93u && dt <= 107u, "k %u: stamp interval %u ms (rx %u ms)",
                      (unsigned)k, (unsigned)dt, (unsigned)drx);
    }
    ck_assert_uint_eq(rx[11] - rx[10], 0u);       /* the burst: receive stamps 0 ms apart */
    ck_assert_uint_ge(t[11] - t[10], 15u);        /* stamps: about a period */
    ck_assert_uint_eq(st.reanchors, 0u);
}
END_TEST

START_TEST(test_stamper_follows_a_drifting_sender_clock)
{
    /* a sender 2 % slower, then one 2 % faster than its nominal 20 ms, with 0..3 ms random
     * delivery delay: the stamps stay within a few ms of the receptions, never after them,
     * and are never re-anchored */
    enum { N = 3000 };
    static uint32_t rx[N], t[N];
    marv_proto_stamper st;
    size_t k;
    int pass;
    for (pass = 0; pass < 2; ++pass) {
        const double period = pass == 0 ? 20.4 : 19.6;
        uint32_t worst = 0u;
        lcg_seed(77u + (uint32_t)pass);
        for (k = 0; k < N; ++k) {
            rx[k] = 5000u + (uint32_t)(period * (double)k + lcg_range(0.0, 3.0));
        }
        ck_assert_int_eq(marv_proto_stamper_init(&st, 20u, 100u), MARV_OK);
        stamp_all(&st, rx, t, N);
        for (k = 0; k < N; ++k) {
            if (rx[k] - t[k] > worst) {
                worst = rx[k] - t[k];
            }
        }
        ck_assert_msg(worst <= 12u, "pass %d: a stamp %u ms before its reception", pass,
                      (unsigned)worst);
        ck_assert_uint_eq(st.reanchors, 0u);
    }
}
END_TEST

START_TEST(test_stamper_reanchors_and_rejects_bad_init)
{
    marv_proto_stamper st;
    marv_can_frame f;
    ck_assert_int_eq(marv_proto_stamper_init(&st, 20u, 100u), MARV_OK);
    f = odom_frame(3u);
    ck_assert_uint_eq(marv_proto_stamper_update(&st, &f, 0xFFFFFFF0u), 0xFFFFFFF0u); /* first */
    f = odom_frame(4u);
    /* across the 2^32 wrap: predicted 0x4, received 0x5 -> 0x4 (lag 1 < 8: no pull) */
    ck_assert_uint_eq(marv_proto_stamper_update(&st, &f, 0x5u), 0x4u);
    f = odom_frame(5u);
    /* received 9 ms after its prediction 0x18: pulled by 1 ms */
    ck_assert_uint_eq(marv_proto_stamper_update(&st, &f, 0x18u + 9u), 0x19u);
    f = odom_frame(4u);
    ck_assert_int_eq(marv_proto_stamper_init(&st, 20u, 100u), MARV_OK);
    ck_assert_uint_eq(marv_proto_stamper_update(&st, &f, 0x5u), 0x5u);
    /* one second of silence (the counter cannot tell how many frames): re-anchored */
    f = odom_frame(5u);
    ck_assert_uint_eq(marv_proto_stamper_update(&st, &f, 1005u), 1005u);
    ck_assert_uint_eq(st.reanchors, 1u);
    /* three frames lost (counter 5 -> 9): the grid goes on, 1005 + 4 * 20 = 1085 (lag 5) */
    f = odom_frame(9u);
    ck_assert_uint_eq(marv_proto_stamper_update(&st, &f, 1090u), 1085u);
    f = odom_frame(10u); /* predicted 1105, received 1100: a stamp never after reception */
    ck_assert_uint_eq(marv_proto_stamper_update(&st, &f, 1100u), 1100u);
    ck_assert_uint_eq(marv_proto_stamper_update(NULL, &f, 7u), 7u);
    ck_assert_uint_eq(marv_proto_stamper_update(&st, NULL, 7u), 7u);
    ck_assert_int_eq(marv_proto_stamper_init(NULL, 20u, 100u), MARV_E_NULL);
    ck_assert_int_eq(marv_proto_stamper_init(&st, 0u, 100u), MARV_E_RANGE);
    ck_assert_int_eq(marv_proto_stamper_init(&st, 20u, 0u), MARV_E_RANGE);
    ck_assert_int_eq(marv_proto_stamper_init(&st, 20u, 320u), MARV_E_RANGE); /* 16 periods */
    ck_assert_int_eq(marv_proto_stamper_init(&st, 20u, 319u), MARV_OK);
    ck_assert_int_eq(marv_proto_stamper_init_default(&st, MARV_PROTO_ID_STOP),
                     MARV_PROTO_E_UNKNOWN_ID);
    ck_assert_int_eq(marv_proto_stamper_init_default(&st, 0x7FFu), MARV_PROTO_E_UNKNOWN_ID);
    ck_assert_int_eq(marv_proto_stamper_init_default(&st, MARV_PROTO_ID_HITCH), MARV_OK);
    ck_assert_uint_eq(st.period_ms, 20u);
}
END_TEST

static Suite *protocol_suite(void)
{
    Suite *s = suite_create("protocol");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, test_crc_check_value);
    tcase_add_test(tc, test_crc_table_matches_definition);
    tcase_add_test(tc, test_crc_residue);
    tcase_add_test(tc, test_crc_autosar_vectors);
    tcase_add_test(tc, test_frame_crc_includes_id);
    tcase_add_test(tc, test_counter_next);
    tcase_add_test(tc, test_frame_table);
    tcase_add_test(tc, test_golden_stop);
    tcase_add_test(tc, test_golden_wheel_cmd);
    tcase_add_test(tc, test_golden_wheel_odom);
    tcase_add_test(tc, test_golden_hitch);
    tcase_add_test(tc, test_golden_ctrl_status);
    tcase_add_test(tc, test_golden_heartbeat);
    tcase_add_test(tc, test_roundtrip_random);
    tcase_add_test(tc, test_unpack_pack_random_payloads);
    tcase_add_test(tc, test_saturation_speeds);
    tcase_add_test(tc, test_saturation_status);
    tcase_add_test(tc, test_saturation_sensors);
    tcase_add_test(tc, test_heartbeat_node_range);
    tcase_add_test(tc, test_unpack_rejects);
    tcase_add_test(tc, test_any_input_is_safe);
    tcase_add_test(tc, test_checker_counts_each_reason);
    tcase_add_test(tc, test_checker_counter_boundaries);
    tcase_add_test(tc, test_checker_counts_missed_frames);
    tcase_add_test(tc, test_checker_timeout_resync);
    tcase_add_test(tc, test_checker_stop_and_init_errors);
    tcase_add_test(tc, test_watchdog);
    tcase_add_test(tc, test_stamper_rebuilds_the_grid_after_a_stall_and_a_burst);
    tcase_add_test(tc, test_stamper_follows_a_drifting_sender_clock);
    tcase_add_test(tc, test_stamper_reanchors_and_rejects_bad_init);
    suite_add_tcase(s, tc);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(protocol_suite());
    int failed;
    srunner_run_all(sr, CK_NORMAL);
    failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}
