/* The marv CAN protocol: pack/unpack, CRC-8, checker, command watchdog. See marv_protocol.h
 * and firmware/protocol/marv.dbc. Integer arithmetic only (no floating point anywhere). */
#include "marv/marv_protocol.h"

#include <stddef.h>
#include <string.h>

/* ---------------------------------------------------------------- frame table */
static const marv_proto_frame_info FRAMES[] = {
    /* id, name, len, has_crc, period_ms, timeout_ms, max_delta */
    {MARV_PROTO_ID_STOP, "STOP", 1u, 0u, 0u, 1000u, 1u},
    {MARV_PROTO_ID_WHEEL_CMD, "WHEEL_CMD", 8u, 1u, 100u, MARV_PROTO_CMD_TIMEOUT_MS, 3u},
    {MARV_PROTO_ID_WHEEL_ODOM, "WHEEL_ODOM", 8u, 1u, 20u, 100u, 5u},
    {MARV_PROTO_ID_HITCH, "HITCH", 8u, 1u, 20u, 100u, 5u},
    {MARV_PROTO_ID_CTRL_STATUS1, "CTRL_STATUS1", 8u, 1u, 100u, 300u, 3u},
    {MARV_PROTO_ID_CTRL_STATUS2, "CTRL_STATUS2", 8u, 1u, 100u, 300u, 3u},
    {MARV_PROTO_ID_HEARTBEAT_BASE + MARV_PROTO_NODE_CONTROLLER, "HEARTBEAT_CONTROLLER", 8u, 1u,
     1000u, 3000u, 3u},
    {MARV_PROTO_ID_HEARTBEAT_BASE + MARV_PROTO_NODE_DRIVE, "HEARTBEAT_DRIVE", 8u, 1u, 1000u,
     3000u, 3u},
    {MARV_PROTO_ID_HEARTBEAT_BASE + MARV_PROTO_NODE_HITCH, "HEARTBEAT_HITCH", 8u, 1u, 1000u,
     3000u, 3u},
};

#define N_FRAMES (sizeof(FRAMES) / sizeof(FRAMES[0]))

size_t marv_proto_frame_count(void) { return N_FRAMES; }

const marv_proto_frame_info *marv_proto_frame_info_at(size_t i)
{
    return (i < N_FRAMES) ? &FRAMES[i] : NULL;
}

const marv_proto_frame_info *marv_proto_frame_info_find(uint32_t id)
{
    size_t i;
    for (i = 0u; i < N_FRAMES; ++i) {
        if (FRAMES[i].id == id) {
            return &FRAMES[i];
        }
    }
    return NULL;
}

/* ---------------------------------------------------------------- bit fields (Intel order) */
/* Fields in the DBC's Intel order: bit k of the payload is bit k % 8 of byte k / 8, a field of
 * len bits (1..32) from bit `start` (start + len <= 64) spans the bytes start/8 ..
 * (start + len - 1)/8; it is moved a byte at a time. put_bits only ORs bits in: the frame's
 * bytes must be zeroed before. */
static uint64_t field_mask(unsigned len)
{
    return (((uint64_t)1u << len) - 1u);
}

static void put_bits(uint8_t d[8], unsigned start, unsigned len, uint32_t v)
{
    uint64_t x = ((uint64_t)v & field_mask(len)) << (start & 7u);
    unsigned i = start >> 3;
    unsigned nb = ((start & 7u) + len + 7u) >> 3;
    for (; nb > 0u; --nb) {
        d[i] = (uint8_t)(d[i] | (uint8_t)(x & 0xFFu));
        ++i;
        x >>= 8;
    }
}

static uint32_t get_bits(const uint8_t d[8], unsigned start, unsigned len)
{
    const unsigned i = start >> 3;
    const unsigned nb = ((start & 7u) + len + 7u) >> 3;
    uint64_t x = 0u;
    unsigned k;
    for (k = 0u; k < nb; ++k) {
        const unsigned sh = 8u * k;
        x |= (uint64_t)d[i + k] << sh;
    }
    return (uint32_t)((x >> (start & 7u)) & field_mask(len));
}

static int32_t sat_i32(int32_t v, int32_t lo, int32_t hi)
{
    return (v < lo) ? lo : ((v > hi) ? hi : v);
}

/* int32 -> 16-bit two's complement field, saturating. */
static uint32_t enc_i16(int32_t v)
{
    return (uint32_t)sat_i32(v, -32768, 32767) & 0xFFFFu;
}

/* 16-bit two's complement field -> int32 (no implementation-defined conversion). */
static int32_t dec_i16(uint32_t raw)
{
    uint32_t r16 = raw;
    r16 &= 0xFFFFu;
    return (r16 >= 0x8000u) ? (int32_t)r16 - 65536 : (int32_t)r16;
}

static uint32_t flag(uint8_t v) { return (v != 0u) ? 1u : 0u; }

/* milli-units -> 12-bit gain field in steps of 2 milli, rounded half up, saturated. */
static uint32_t enc_gain(int32_t milli)
{
    int32_t raw;
    if (milli <= 0) {
        return 0u;
    }
    raw = milli / 2 + milli % 2; /* no overflow, unlike (milli + 1) / 2 */
    return (uint32_t)sat_i32(raw, 0, 4095);
}

static int32_t dec_gain(uint32_t raw)
{
    const uint32_t g12 = raw & 0xFFFu;
    return (int32_t)g12 * 2;
}

/* ---------------------------------------------------------------- CRC and counters */
/* CRC-8/SAE-J1850 by table: entry i is the register after shifting byte i through the 8 steps
 * of the polynomial 0x1D (MSB first) from 0; crc' = T[crc ^ byte]. 256 bytes of flash instead
 * of 8 shift steps per byte (about 12 times fewer instructions on a Cortex-M). The unit tests
 * check every entry against the bitwise definition and the catalogue's check value. */
/* cppcheck-suppress misra-c2012-8.9 ; the generated 256-byte CRC-8 table stays at file scope beside its polynomial's description; only marv_crc8_j1850 reads it, at block scope it would be the same static const object */
static const uint8_t crc8_table[256] = {
    0x00u, 0x1Du, 0x3Au, 0x27u, 0x74u, 0x69u, 0x4Eu, 0x53u, 0xE8u, 0xF5u, 0xD2u, 0xCFu,
    0x9Cu, 0x81u, 0xA6u, 0xBBu, 0xCDu, 0xD0u, 0xF7u, 0xEAu, 0xB9u, 0xA4u, 0x83u, 0x9Eu,
    0x25u, 0x38u, 0x1Fu, 0x02u, 0x51u, 0x4Cu, 0x6Bu, 0x76u, 0x87u, 0x9Au, 0xBDu, 0xA0u,
    0xF3u, 0xEEu, 0xC9u, 0xD4u, 0x6Fu, 0x72u, 0x55u, 0x48u, 0x1Bu, 0x06u, 0x21u, 0x3Cu,
    0x4Au, 0x57u, 0x70u, 0x6Du, 0x3Eu, 0x23u, 0x04u, 0x19u, 0xA2u, 0xBFu, 0x98u, 0x85u,
    0xD6u, 0xCBu, 0xECu, 0xF1u, 0x13u, 0x0Eu, 0x29u, 0x34u, 0x67u, 0x7Au, 0x5Du, 0x40u,
    0xFBu, 0xE6u, 0xC1u, 0xDCu, 0x8Fu, 0x92u, 0xB5u, 0xA8u, 0xDEu, 0xC3u, 0xE4u, 0xF9u,
    0xAAu, 0xB7u, 0x90u, 0x8Du, 0x36u, 0x2Bu, 0x0Cu, 0x11u, 0x42u, 0x5Fu, 0x78u, 0x65u,
    0x94u, 0x89u, 0xAEu, 0xB3u, 0xE0u, 0xFDu, 0xDAu, 0xC7u, 0x7Cu, 0x61u, 0x46u, 0x5Bu,
    0x08u, 0x15u, 0x32u, 0x2Fu, 0x59u, 0x44u, 0x63u, 0x7Eu, 0x2Du, 0x30u, 0x17u, 0x0Au,
    0xB1u, 0xACu, 0x8Bu, 0x96u, 0xC5u, 0xD8u, 0xFFu, 0xE2u, 0x26u, 0x3Bu, 0x1Cu, 0x01u,
    0x52u, 0x4Fu, 0x68u, 0x75u, 0xCEu, 0xD3u, 0xF4u, 0xE9u, 0xBAu, 0xA7u, 0x80u, 0x9Du,
    0xEBu, 0xF6u, 0xD1u, 0xCCu, 0x9Fu, 0x82u, 0xA5u, 0xB8u, 0x03u, 0x1Eu, 0x39u, 0x24u,
    0x77u, 0x6Au, 0x4Du, 0x50u, 0xA1u, 0xBCu, 0x9Bu, 0x86u, 0xD5u, 0xC8u, 0xEFu, 0xF2u,
    0x49u, 0x54u, 0x73u, 0x6Eu, 0x3Du, 0x20u, 0x07u, 0x1Au, 0x6Cu, 0x71u, 0x56u, 0x4Bu,
    0x18u, 0x05u, 0x22u, 0x3Fu, 0x84u, 0x99u, 0xBEu, 0xA3u, 0xF0u, 0xEDu, 0xCAu, 0xD7u,
    0x35u, 0x28u, 0x0Fu, 0x12u, 0x41u, 0x5Cu, 0x7Bu, 0x66u, 0xDDu, 0xC0u, 0xE7u, 0xFAu,
    0xA9u, 0xB4u, 0x93u, 0x8Eu, 0xF8u, 0xE5u, 0xC2u, 0xDFu, 0x8Cu, 0x91u, 0xB6u, 0xABu,
    0x10u, 0x0Du, 0x2Au, 0x37u, 0x64u, 0x79u, 0x5Eu, 0x43u, 0xB2u, 0xAFu, 0x88u, 0x95u,
    0xC6u, 0xDBu, 0xFCu, 0xE1u, 0x5Au, 0x47u, 0x60u, 0x7Du, 0x2Eu, 0x33u, 0x14u, 0x09u,
    0x7Fu, 0x62u, 0x45u, 0x58u, 0x0Bu, 0x16u, 0x31u, 0x2Cu, 0x97u, 0x8Au, 0xADu, 0xB0u,
    0xE3u, 0xFEu, 0xD9u, 0xC4u,
};

uint8_t marv_crc8_j1850(const uint8_t *data, size_t len)
{
    uint8_t crc = 0xFFu;
    size_t i;
    if (data == NULL) {
        return (uint8_t)(crc ^ 0xFFu);
    }
    for (i = 0u; i < len; ++i) {
        crc = crc8_table[(uint8_t)(crc ^ data[i])];
    }
    return (uint8_t)(crc ^ 0xFFu);
}

uint8_t marv_proto_frame_crc(uint32_t id, const uint8_t data[7])
{
    uint8_t buf[9];
    buf[0] = (uint8_t)((id >> 8) & 0x07u);
    buf[1] = (uint8_t)(id & 0xFFu);
    if (data != NULL) {
        (void)memcpy(&buf[2], data, 7u);
    } else {
        (void)memset(&buf[2], 0, 7u);
    }
    return marv_crc8_j1850(buf, sizeof buf);
}

uint8_t marv_proto_counter_next(uint8_t c) { return (uint8_t)((c + 1u) & 0x0Fu); }

/* ---------------------------------------------------------------- common framing */
static void frame_begin(marv_can_frame *f, uint32_t id, uint8_t len)
{
    f->id = id;
    f->len = len;
    (void)memset(f->data, 0, sizeof f->data);
}

/* Counter into bits 52..55 and CRC into byte 7. */
static void frame_seal(marv_can_frame *f, uint8_t counter)
{
    put_bits(f->data, 52u, 4u, (uint32_t)counter & 0x0Fu);
    f->data[7] = marv_proto_frame_crc(f->id, f->data);
}

static uint8_t frame_counter(const marv_can_frame *f)
{
    return (uint8_t)get_bits(f->data, 52u, 4u);
}

/* Identifier, DLC 8 and CRC of a CRC-protected frame. */
static int frame_verify(const marv_can_frame *f, uint32_t id)
{
    if (f->id != id) {
        return MARV_PROTO_E_ID;
    }
    if (f->len != MARV_PROTO_DLC) {
        return MARV_PROTO_E_LEN;
    }
    if (marv_proto_frame_crc(f->id, f->data) != f->data[7]) {
        return MARV_PROTO_E_CRC;
    }
    return MARV_OK;
}

/* ---------------------------------------------------------------- STOP */
int marv_proto_pack_stop(const marv_msg_stop *m, marv_can_frame *f)
{
    if (m == NULL || f == NULL) {
        return MARV_E_NULL;
    }
    frame_begin(f, MARV_PROTO_ID_STOP, 1u);
    f->data[0] = (uint8_t)flag(m->request);
    return MARV_OK;
}

int marv_proto_unpack_stop(const marv_can_frame *f, marv_msg_stop *m)
{
    if (m == NULL || f == NULL) {
        return MARV_E_NULL;
    }
    if (f->id != MARV_PROTO_ID_STOP) {
        return MARV_PROTO_E_ID;
    }
    if (f->len < 1u || f->len > 8u) {
        return MARV_PROTO_E_LEN;
    }
    m->request = f->data[0];
    return MARV_OK;
}

/* ---------------------------------------------------------------- WHEEL_CMD */
int marv_proto_pack_wheel_cmd(const marv_msg_wheel_cmd *m, marv_can_frame *f)
{
    if (m == NULL || f == NULL) {
        return MARV_E_NULL;
    }
    frame_begin(f, MARV_PROTO_ID_WHEEL_CMD, MARV_PROTO_DLC);
    put_bits(f->data, 0u, 16u, enc_i16(m->left_mm_s));
    put_bits(f->data, 16u, 16u, enc_i16(m->right_mm_s));
    put_bits(f->data, 32u, 1u, flag(m->enable));
    frame_seal(f, m->counter);
    return MARV_OK;
}

int marv_proto_unpack_wheel_cmd(const marv_can_frame *f, marv_msg_wheel_cmd *m)
{
    int rc;
    if (m == NULL || f == NULL) {
        return MARV_E_NULL;
    }
    rc = frame_verify(f, MARV_PROTO_ID_WHEEL_CMD);
    if (rc != MARV_OK) {
        return rc;
    }
    m->left_mm_s = dec_i16(get_bits(f->data, 0u, 16u));
    m->right_mm_s = dec_i16(get_bits(f->data, 16u, 16u));
    m->enable = (uint8_t)get_bits(f->data, 32u, 1u);
    m->counter = frame_counter(f);
    return MARV_OK;
}

/* ---------------------------------------------------------------- WHEEL_ODOM */
int marv_proto_pack_wheel_odom(const marv_msg_wheel_odom *m, marv_can_frame *f)
{
    if (m == NULL || f == NULL) {
        return MARV_E_NULL;
    }
    frame_begin(f, MARV_PROTO_ID_WHEEL_ODOM, MARV_PROTO_DLC);
    put_bits(f->data, 0u, 24u, m->left_ticks & MARV_PROTO_TICKS_MASK);
    put_bits(f->data, 24u, 24u, m->right_ticks & MARV_PROTO_TICKS_MASK);
    put_bits(f->data, 48u, 1u, flag(m->drive_enabled));
    put_bits(f->data, 49u, 1u, flag(m->cmd_timeout));
    put_bits(f->data, 50u, 1u, flag(m->estop));
    put_bits(f->data, 51u, 1u, flag(m->drive_fault));
    frame_seal(f, m->counter);
    return MARV_OK;
}

int marv_proto_unpack_wheel_odom(const marv_can_frame *f, marv_msg_wheel_odom *m)
{
    int rc;
    if (m == NULL || f == NULL) {
        return MARV_E_NULL;
    }
    rc = frame_verify(f, MARV_PROTO_ID_WHEEL_ODOM);
    if (rc != MARV_OK) {
        return rc;
    }
    m->left_ticks = get_bits(f->data, 0u, 24u);
    m->right_ticks = get_bits(f->data, 24u, 24u);
    m->drive_enabled = (uint8_t)get_bits(f->data, 48u, 1u);
    m->cmd_timeout = (uint8_t)get_bits(f->data, 49u, 1u);
    m->estop = (uint8_t)get_bits(f->data, 50u, 1u);
    m->drive_fault = (uint8_t)get_bits(f->data, 51u, 1u);
    m->counter = frame_counter(f);
    return MARV_OK;
}

/* ---------------------------------------------------------------- HITCH */
int marv_proto_pack_hitch(const marv_msg_hitch *m, marv_can_frame *f)
{
    unsigned k;
    if (m == NULL || f == NULL) {
        return MARV_E_NULL;
    }
    frame_begin(f, MARV_PROTO_ID_HITCH, MARV_PROTO_DLC);
    for (k = 0u; k < MARV_PROTO_HITCH_MAX; ++k) {
        const uint32_t c = (m->count[k] > MARV_PROTO_HITCH_COUNT_MAX) ? MARV_PROTO_HITCH_COUNT_MAX
                                                                      : m->count[k];
        put_bits(f->data, 12u * k, 12u, c);
    }
    put_bits(f->data, 48u, 4u, (uint32_t)m->valid & 0x0Fu);
    frame_seal(f, m->counter);
    return MARV_OK;
}

int marv_proto_unpack_hitch(const marv_can_frame *f, marv_msg_hitch *m)
{
    unsigned k;
    int rc;
    if (m == NULL || f == NULL) {
        return MARV_E_NULL;
    }
    rc = frame_verify(f, MARV_PROTO_ID_HITCH);
    if (rc != MARV_OK) {
        return rc;
    }
    for (k = 0u; k < MARV_PROTO_HITCH_MAX; ++k) {
        m->count[k] = get_bits(f->data, 12u * k, 12u);
    }
    m->valid = (uint8_t)get_bits(f->data, 48u, 4u);
    m->counter = frame_counter(f);
    return MARV_OK;
}

/* ---------------------------------------------------------------- CTRL_STATUS1/2 */
int marv_proto_pack_ctrl_status1(const marv_msg_ctrl_status1 *m, marv_can_frame *f)
{
    uint32_t faults;
    if (m == NULL || f == NULL) {
        return MARV_E_NULL;
    }
    frame_begin(f, MARV_PROTO_ID_CTRL_STATUS1, MARV_PROTO_DLC);
    faults = m->faults & 0x7FFFu;
    if ((m->faults & 0xFFFF8000u) != 0u) {
        faults |= MARV_PROTO_FAULT_OTHER;
    }
    put_bits(f->data, 0u, 16u, faults);
    put_bits(f->data, 16u, 16u, enc_i16(m->cross_track_mm));
    put_bits(f->data, 32u, 16u, enc_i16(m->u0ref_mm_s));
    put_bits(f->data, 48u, 4u, (m->mode > 15u) ? 15u : (uint32_t)m->mode);
    frame_seal(f, m->counter);
    return MARV_OK;
}

int marv_proto_unpack_ctrl_status1(const marv_can_frame *f, marv_msg_ctrl_status1 *m)
{
    int rc;
    if (m == NULL || f == NULL) {
        return MARV_E_NULL;
    }
    rc = frame_verify(f, MARV_PROTO_ID_CTRL_STATUS1);
    if (rc != MARV_OK) {
        return rc;
    }
    m->faults = get_bits(f->data, 0u, 16u);
    m->cross_track_mm = dec_i16(get_bits(f->data, 16u, 16u));
    m->u0ref_mm_s = dec_i16(get_bits(f->data, 32u, 16u));
    m->mode = (uint8_t)get_bits(f->data, 48u, 4u);
    m->counter = frame_counter(f);
    return MARV_OK;
}

int marv_proto_pack_ctrl_status2(const marv_msg_ctrl_status2 *m, marv_can_frame *f)
{
    if (m == NULL || f == NULL) {
        return MARV_E_NULL;
    }
    frame_begin(f, MARV_PROTO_ID_CTRL_STATUS2, MARV_PROTO_DLC);
    put_bits(f->data, 0u, 16u, enc_i16(m->w0ref_mrad_s));
    put_bits(f->data, 16u, 12u, enc_gain(m->k1_milli));
    put_bits(f->data, 28u, 12u, enc_gain(m->ku_milli));
    put_bits(f->data, 40u, 12u, enc_gain(m->kw_milli));
    frame_seal(f, m->counter);
    return MARV_OK;
}

int marv_proto_unpack_ctrl_status2(const marv_can_frame *f, marv_msg_ctrl_status2 *m)
{
    int rc;
    if (m == NULL || f == NULL) {
        return MARV_E_NULL;
    }
    rc = frame_verify(f, MARV_PROTO_ID_CTRL_STATUS2);
    if (rc != MARV_OK) {
        return rc;
    }
    m->w0ref_mrad_s = dec_i16(get_bits(f->data, 0u, 16u));
    m->k1_milli = dec_gain(get_bits(f->data, 16u, 12u));
    m->ku_milli = dec_gain(get_bits(f->data, 28u, 12u));
    m->kw_milli = dec_gain(get_bits(f->data, 40u, 12u));
    m->counter = frame_counter(f);
    return MARV_OK;
}

/* ---------------------------------------------------------------- HEARTBEAT */
int marv_proto_pack_heartbeat(const marv_msg_heartbeat *m, marv_can_frame *f)
{
    if (m == NULL || f == NULL) {
        return MARV_E_NULL;
    }
    if (m->node_id < 1u || m->node_id > 127u) {
        return MARV_E_RANGE;
    }
    frame_begin(f, MARV_PROTO_ID_HEARTBEAT_BASE + (uint32_t)m->node_id, MARV_PROTO_DLC);
    put_bits(f->data, 0u, 8u, m->node_id);
    put_bits(f->data, 8u, 8u, m->state);
    put_bits(f->data, 16u, 32u, m->uptime_ms);
    frame_seal(f, m->counter);
    return MARV_OK;
}

int marv_proto_unpack_heartbeat(const marv_can_frame *f, marv_msg_heartbeat *m)
{
    int rc;
    if (m == NULL || f == NULL) {
        return MARV_E_NULL;
    }
    if (f->id <= MARV_PROTO_ID_HEARTBEAT_BASE || f->id > MARV_PROTO_ID_HEARTBEAT_BASE + 127u) {
        return MARV_PROTO_E_ID;
    }
    rc = frame_verify(f, f->id);
    if (rc != MARV_OK) {
        return rc;
    }
    if ((uint32_t)f->data[0] != f->id - MARV_PROTO_ID_HEARTBEAT_BASE) {
        return MARV_PROTO_E_ID;
    }
    m->node_id = f->data[0];
    m->state = f->data[1];
    m->uptime_ms = get_bits(f->data, 16u, 32u);
    m->counter = frame_counter(f);
    return MARV_OK;
}

/* ---------------------------------------------------------------- checker */
int marv_proto_checker_init(marv_proto_checker *c, uint32_t id, uint8_t max_delta,
                            uint32_t timeout_ms)
{
    const marv_proto_frame_info *fi;
    if (c == NULL) {
        return MARV_E_NULL;
    }
    fi = marv_proto_frame_info_find(id);
    if (fi == NULL) {
        return MARV_PROTO_E_UNKNOWN_ID;
    }
    if (max_delta < 1u || max_delta > 7u) {
        return MARV_PROTO_E_MAX_DELTA;
    }
    if (timeout_ms == 0u || timeout_ms >= 0x80000000u) {
        return MARV_PROTO_E_TIMEOUT;
    }
    (void)memset(c, 0, sizeof *c);
    c->id = id;
    c->has_crc = fi->has_crc;
    c->len = fi->len;
    c->max_delta = max_delta;
    c->timeout_ms = timeout_ms;
    return MARV_OK;
}

int marv_proto_checker_init_default(marv_proto_checker *c, uint32_t id)
{
    const marv_proto_frame_info *fi = marv_proto_frame_info_find(id);
    if (c == NULL) {
        return MARV_E_NULL;
    }
    if (fi == NULL) {
        return MARV_PROTO_E_UNKNOWN_ID;
    }
    return marv_proto_checker_init(c, id, fi->max_delta, fi->timeout_ms);
}

int marv_proto_checker_check(marv_proto_checker *c, const marv_can_frame *f, uint32_t now_ms)
{
    uint8_t counter;
    if (c == NULL || f == NULL) {
        return MARV_E_NULL;
    }
    if (f->id != c->id) {
        c->stats.bad_id++;
        return MARV_PROTO_E_ID;
    }
    if (!c->has_crc) {
        if (f->len < 1u || f->len > 8u) {
            c->stats.bad_len++;
            return MARV_PROTO_E_LEN;
        }
        c->stats.accepted++;
        return MARV_OK;
    }
    if (f->len != c->len) {
        c->stats.bad_len++;
        return MARV_PROTO_E_LEN;
    }
    if (marv_proto_frame_crc(f->id, f->data) != f->data[7]) {
        c->stats.bad_crc++;
        return MARV_PROTO_E_CRC;
    }
    counter = frame_counter(f);
    if (!c->have_last || (uint32_t)(now_ms - c->last_ms) >= c->timeout_ms) {
        c->stats.resyncs++;
    } else {
        const unsigned d = ((unsigned)counter - (unsigned)c->last_counter) & 0x0Fu;
        if (d == 0u) {
            c->stats.repeated++;
            return MARV_PROTO_E_REPEATED;
        }
        if (d >= MARV_PROTO_COUNTER_MOD / 2u) {
            c->stats.stale++;
            return MARV_PROTO_E_STALE;
        }
        if (d > c->max_delta) {
            c->stats.jump++;
            return MARV_PROTO_E_JUMP;
        }
        c->stats.missed += d - 1u;
    }
    c->have_last = 1u;
    c->last_counter = counter;
    c->last_ms = now_ms;
    c->stats.accepted++;
    return MARV_OK;
}

/* ---------------------------------------------------------------- sample times */
int marv_proto_stamper_init(marv_proto_stamper *s, uint32_t period_ms, uint32_t max_lag_ms)
{
    if (s == NULL) {
        return MARV_E_NULL;
    }
    if (period_ms == 0u || period_ms > 10000u || max_lag_ms == 0u ||
        max_lag_ms >= 16u * period_ms) {
        return MARV_E_RANGE;
    }
    s->period_ms = period_ms;
    s->max_lag_ms = max_lag_ms;
    s->t_ms = 0u;
    s->have = 0u;
    s->last_counter = 0u;
    s->reanchors = 0u;
    return MARV_OK;
}

int marv_proto_stamper_init_default(marv_proto_stamper *s, uint32_t id)
{
    const marv_proto_frame_info *fi = marv_proto_frame_info_find(id);
    if (s == NULL) {
        return MARV_E_NULL;
    }
    if (fi == NULL || fi->period_ms == 0u || !fi->has_crc) {
        return MARV_PROTO_E_UNKNOWN_ID;
    }
    /* 14 periods: below the 16 a 4-bit counter can tell apart */
    return marv_proto_stamper_init(s, fi->period_ms, 14u * fi->period_ms);
}

uint32_t marv_proto_stamper_update(marv_proto_stamper *s, const marv_can_frame *f, uint32_t rx_ms)
{
    uint8_t counter;
    uint32_t d;
    uint32_t predicted;
    uint32_t t;
    int32_t lag;
    if (s == NULL || f == NULL) {
        return rx_ms;
    }
    counter = frame_counter(f);
    if (!s->have) {
        s->have = 1u;
        s->last_counter = counter;
        s->t_ms = rx_ms;
        return rx_ms;
    }
    d = ((uint32_t)counter - (uint32_t)s->last_counter) & 0x0Fu;
    if (d == 0u) {
        d = 1u; /* not an accepted frame of this stream: treat it as the next one */
    }
    predicted = s->t_ms + d * s->period_ms;
    /* signed difference modulo 2^32, without relying on implementation-defined conversion */
    {
        const uint32_t u = rx_ms - predicted;
        const uint32_t nu = ~u;
        lag = (u & 0x80000000u) != 0u ? -(int32_t)nu - 1 : (int32_t)u;
    }
    if (lag > (int32_t)s->max_lag_ms || lag < -(int32_t)s->max_lag_ms) {
        t = rx_ms;
        s->reanchors++;
    } else {
        /* a pull of at most 1 ms per frame (5 % of a 20-ms period), and only while the lag
         * is small (up to two periods): enough to follow any real clock drift; a frame later
         * than that was delayed, and does not move the grid. (An early frame needs no pull:
         * the clip to the reception below already moves the grid back.) */
        const uint32_t two_pu = 2u * s->period_ms;
        const int32_t two_p = (int32_t)two_pu;
        t = predicted + ((lag >= 8 && lag <= two_p) ? 1u : 0u);
    }
    if (((rx_ms - t) & 0x80000000u) != 0u) {
        t = rx_ms; /* never after the reception */
    }
    s->t_ms = t;
    s->last_counter = counter;
    return t;
}

/* ---------------------------------------------------------------- command watchdog */
int marv_cmd_watchdog_init(marv_cmd_watchdog *w, uint32_t timeout_ms)
{
    if (w == NULL) {
        return MARV_E_NULL;
    }
    if (timeout_ms == 0u || timeout_ms >= 0x80000000u) {
        return MARV_PROTO_E_TIMEOUT;
    }
    w->timeout_ms = timeout_ms;
    w->last_ms = 0u;
    w->fed = 0u;
    return MARV_OK;
}

void marv_cmd_watchdog_feed(marv_cmd_watchdog *w, uint32_t now_ms)
{
    if (w == NULL) {
        return;
    }
    w->last_ms = now_ms;
    w->fed = 1u;
}

int marv_cmd_watchdog_expired(marv_cmd_watchdog *w, uint32_t now_ms)
{
    uint32_t age;
    if (w == NULL || !w->fed || w->timeout_ms == 0u) {
        return 1;
    }
    age = now_ms - w->last_ms;
    if (age >= 0x80000000u) {
        return 0; /* now is (slightly) before the feed */
    }
    if (age >= w->timeout_ms) {
        w->fed = 0u; /* latch */
        return 1;
    }
    return 0;
}
