/* marv_codec: encode integer field values of a marv frame to hex, decode hex to field values,
 * one JSON object per line, for cross-checking the C packer against the DBC (cantools).
 *
 *   marv_codec list                          frames and their fields
 *   marv_codec encode NAME [Field=VALUE ...] pack (missing fields are 0; HEARTBEAT_* NodeId
 *                                            defaults to the message's node)
 *   marv_codec decode ID#HEX | ID HEX        unpack (candump/cansend notation, ID in hex)
 *   marv_codec crc HEX                       CRC-8/SAE-J1850 of the bytes
 *   marv_codec -                             read such commands from stdin, one per line
 *
 * Field names are the DBC signal names; values are the integer engineering units of the C API
 * (mm/s, mm, mrad/s, milli-units for gains, raw counts/ticks/bits), i.e. the DBC's physical
 * value times 1000 for scaled signals and the raw value otherwise. Exit status: 0 ok, 2 usage
 * or invalid input (in `-` mode: the number of failing lines, capped at 100).
 */
#define _GNU_SOURCE
#include <errno.h>
#include <inttypes.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "marv/marv_protocol.h"

typedef enum { T_I32, T_U32, T_U8, T_BIT } ftype;

typedef struct {
    const char *name;
    size_t off;
    ftype type;
    unsigned bit; /* T_BIT: bit of the uint8_t at off */
} field;

typedef union {
    marv_msg_stop stop;
    marv_msg_wheel_cmd cmd;
    marv_msg_wheel_odom odom;
    marv_msg_hitch hitch;
    marv_msg_ctrl_status1 st1;
    marv_msg_ctrl_status2 st2;
    marv_msg_heartbeat hb;
} any_msg;

typedef struct {
    const char *name;
    const field *fields;
    size_t n_fields;
    int (*pack)(const any_msg *m, marv_can_frame *f);
    int (*unpack)(const marv_can_frame *f, any_msg *m);
} msgdef;

/* s.member is a member designator inside offsetof, which cannot be parenthesised */
#define FLD(n, t, s, member) {(n), offsetof(any_msg, s.member), (t), 0u} /* NOLINT(bugprone-macro-parentheses) */
#define BIT(n, s, member, b) {(n), offsetof(any_msg, s.member), T_BIT, (b)} /* NOLINT(bugprone-macro-parentheses) */

static const field F_STOP[] = {FLD("StopRequest", T_U8, stop, request)};
static const field F_CMD[] = {FLD("LeftSpeed", T_I32, cmd, left_mm_s),
                              FLD("RightSpeed", T_I32, cmd, right_mm_s),
                              FLD("Enable", T_U8, cmd, enable),
                              FLD("Counter", T_U8, cmd, counter)};
static const field F_ODOM[] = {FLD("LeftTicks", T_U32, odom, left_ticks),
                               FLD("RightTicks", T_U32, odom, right_ticks),
                               FLD("DriveEnabled", T_U8, odom, drive_enabled),
                               FLD("CmdTimeout", T_U8, odom, cmd_timeout),
                               FLD("EStop", T_U8, odom, estop),
                               FLD("DriveFault", T_U8, odom, drive_fault),
                               FLD("Counter", T_U8, odom, counter)};
static const field F_HITCH[] = {
    FLD("Count1", T_U32, hitch, count[0]), FLD("Count2", T_U32, hitch, count[1]),
    FLD("Count3", T_U32, hitch, count[2]), FLD("Count4", T_U32, hitch, count[3]),
    BIT("Valid1", hitch, valid, 0u),       BIT("Valid2", hitch, valid, 1u),
    BIT("Valid3", hitch, valid, 2u),       BIT("Valid4", hitch, valid, 3u),
    FLD("Counter", T_U8, hitch, counter)};
static const field F_ST1[] = {FLD("Fault", T_U32, st1, faults),
                              FLD("CrossTrack", T_I32, st1, cross_track_mm),
                              FLD("U0Ref", T_I32, st1, u0ref_mm_s),
                              FLD("Mode", T_U8, st1, mode), FLD("Counter", T_U8, st1, counter)};
static const field F_ST2[] = {FLD("W0Ref", T_I32, st2, w0ref_mrad_s),
                              FLD("K1", T_I32, st2, k1_milli), FLD("Ku", T_I32, st2, ku_milli),
                              FLD("Kw", T_I32, st2, kw_milli),
                              FLD("Counter", T_U8, st2, counter)};
static const field F_HB[] = {FLD("NodeId", T_U8, hb, node_id), FLD("State", T_U8, hb, state),
                             FLD("Uptime", T_U32, hb, uptime_ms),
                             FLD("Counter", T_U8, hb, counter)};

static int p_stop(const any_msg *m, marv_can_frame *f)
{
    return marv_proto_pack_stop(&m->stop, f);
}
static int u_stop(const marv_can_frame *f, any_msg *m)
{
    return marv_proto_unpack_stop(f, &m->stop);
}
static int p_cmd(const any_msg *m, marv_can_frame *f)
{
    return marv_proto_pack_wheel_cmd(&m->cmd, f);
}
static int u_cmd(const marv_can_frame *f, any_msg *m)
{
    return marv_proto_unpack_wheel_cmd(f, &m->cmd);
}
static int p_odom(const any_msg *m, marv_can_frame *f)
{
    return marv_proto_pack_wheel_odom(&m->odom, f);
}
static int u_odom(const marv_can_frame *f, any_msg *m)
{
    return marv_proto_unpack_wheel_odom(f, &m->odom);
}
static int p_hitch(const any_msg *m, marv_can_frame *f)
{
    return marv_proto_pack_hitch(&m->hitch, f);
}
static int u_hitch(const marv_can_frame *f, any_msg *m)
{
    return marv_proto_unpack_hitch(f, &m->hitch);
}
static int p_st1(const any_msg *m, marv_can_frame *f)
{
    return marv_proto_pack_ctrl_status1(&m->st1, f);
}
static int u_st1(const marv_can_frame *f, any_msg *m)
{
    return marv_proto_unpack_ctrl_status1(f, &m->st1);
}
static int p_st2(const any_msg *m, marv_can_frame *f)
{
    return marv_proto_pack_ctrl_status2(&m->st2, f);
}
static int u_st2(const marv_can_frame *f, any_msg *m)
{
    return marv_proto_unpack_ctrl_status2(f, &m->st2);
}
static int p_hb(const any_msg *m, marv_can_frame *f)
{
    return marv_proto_pack_heartbeat(&m->hb, f);
}
static int u_hb(const marv_can_frame *f, any_msg *m)
{
    return marv_proto_unpack_heartbeat(f, &m->hb);
}

#define NF(a) (sizeof(a) / sizeof((a)[0]))
static const msgdef MSGS[] = {
    {"STOP", F_STOP, NF(F_STOP), p_stop, u_stop},
    {"WHEEL_CMD", F_CMD, NF(F_CMD), p_cmd, u_cmd},
    {"WHEEL_ODOM", F_ODOM, NF(F_ODOM), p_odom, u_odom},
    {"HITCH", F_HITCH, NF(F_HITCH), p_hitch, u_hitch},
    {"CTRL_STATUS1", F_ST1, NF(F_ST1), p_st1, u_st1},
    {"CTRL_STATUS2", F_ST2, NF(F_ST2), p_st2, u_st2},
    {"HEARTBEAT_CONTROLLER", F_HB, NF(F_HB), p_hb, u_hb},
    {"HEARTBEAT_DRIVE", F_HB, NF(F_HB), p_hb, u_hb},
    {"HEARTBEAT_HITCH", F_HB, NF(F_HB), p_hb, u_hb},
};

static const msgdef *find_msg(const char *name)
{
    size_t i;
    for (i = 0u; i < NF(MSGS); ++i) {
        if (strcmp(MSGS[i].name, name) == 0) {
            return &MSGS[i];
        }
    }
    return NULL;
}

static const marv_proto_frame_info *info_by_name(const char *name)
{
    size_t i;
    for (i = 0u; i < marv_proto_frame_count(); ++i) {
        if (strcmp(marv_proto_frame_info_at(i)->name, name) == 0) {
            return marv_proto_frame_info_at(i);
        }
    }
    return NULL;
}

static void print_error(const char *op, const char *msg, const char *arg)
{
    printf("{\"op\":\"%s\",\"status\":\"error\",\"error\":\"%s%s%s\"}\n", op, msg,
           arg ? ": " : "", arg ? arg : "");
}

static void print_hex(const marv_can_frame *f)
{
    unsigned i;
    for (i = 0u; i < f->len; ++i) {
        printf("%02X", (unsigned)f->data[i]);
    }
}

static int set_field(any_msg *m, const field *fd, long long v)
{
    unsigned char *base = (unsigned char *)m + fd->off;
    switch (fd->type) {
    case T_I32: {
        int32_t x;
        if (v < INT32_MIN || v > INT32_MAX) {
            return -1;
        }
        x = (int32_t)v;
        memcpy(base, &x, sizeof x);
        return 0;
    }
    case T_U32: {
        uint32_t x;
        if (v < 0 || v > (long long)UINT32_MAX) {
            return -1;
        }
        x = (uint32_t)v;
        memcpy(base, &x, sizeof x);
        return 0;
    }
    case T_U8:
        if (v < 0 || v > 255) {
            return -1;
        }
        *base = (uint8_t)v;
        return 0;
    case T_BIT:
        if (v < 0 || v > 255) {
            return -1;
        }
        if (v != 0) {
            *base = (uint8_t)(*base | (1u << fd->bit));
        } else {
            *base = (uint8_t)(*base & ~(1u << fd->bit));
        }
        return 0;
    }
    return -1;
}

static long long get_field(const any_msg *m, const field *fd)
{
    const unsigned char *base = (const unsigned char *)m + fd->off;
    switch (fd->type) {
    case T_I32: {
        int32_t x;
        memcpy(&x, base, sizeof x);
        return x;
    }
    case T_U32: {
        uint32_t x;
        memcpy(&x, base, sizeof x);
        return x;
    }
    case T_U8:
        return *base;
    case T_BIT:
        return (*base >> fd->bit) & 1u;
    }
    return 0;
}

static int cmd_list(void)
{
    size_t i, k;
    for (i = 0u; i < NF(MSGS); ++i) {
        const marv_proto_frame_info *fi = info_by_name(MSGS[i].name);
        if (fi == NULL) {
            print_error("list", "frame missing from the frame table", MSGS[i].name);
            return 2;
        }
        printf("{\"op\":\"list\",\"name\":\"%s\",\"id\":%u,\"len\":%u,\"has_crc\":%s,"
               "\"period_ms\":%u,\"timeout_ms\":%u,\"max_delta\":%u,\"fields\":[",
               fi->name, (unsigned)fi->id, (unsigned)fi->len, fi->has_crc ? "true" : "false",
               (unsigned)fi->period_ms, (unsigned)fi->timeout_ms, (unsigned)fi->max_delta);
        for (k = 0u; k < MSGS[i].n_fields; ++k) {
            printf("%s\"%s\"", k ? "," : "", MSGS[i].fields[k].name);
        }
        printf("%s]}\n", MSGS[i].unpack == u_stop ? "" : ",\"CRC\"");
    }
    return 0;
}

static int cmd_encode(int argc, char **argv)
{
    const msgdef *md;
    const marv_proto_frame_info *fi;
    any_msg m;
    marv_can_frame f;
    int i, rc;
    if (argc < 1) {
        print_error("encode", "usage: encode NAME [Field=VALUE ...]", NULL);
        return 2;
    }
    md = find_msg(argv[0]);
    fi = info_by_name(argv[0]);
    if (md == NULL || fi == NULL) {
        print_error("encode", "unknown frame", argv[0]);
        return 2;
    }
    memset(&m, 0, sizeof m);
    if (md->pack == p_hb) {
        m.hb.node_id = (uint8_t)(fi->id - MARV_PROTO_ID_HEARTBEAT_BASE);
    }
    for (i = 1; i < argc; ++i) {
        const char *eq = strchr(argv[i], '=');
        size_t k, nlen;
        char *end = NULL;
        long long v;
        const field *fd = NULL;
        if (eq == NULL) {
            print_error("encode", "expected Field=VALUE", argv[i]);
            return 2;
        }
        nlen = (size_t)(eq - argv[i]);
        for (k = 0u; k < md->n_fields; ++k) {
            if (strlen(md->fields[k].name) == nlen &&
                strncmp(md->fields[k].name, argv[i], nlen) == 0) {
                fd = &md->fields[k];
            }
        }
        if (fd == NULL) {
            print_error("encode", "unknown field", argv[i]);
            return 2;
        }
        errno = 0;
        v = strtoll(eq + 1, &end, 0);
        if (errno != 0 || end == eq + 1 || *end != '\0' || set_field(&m, fd, v) != 0) {
            print_error("encode", "value invalid or outside the field's C type", argv[i]);
            return 2;
        }
    }
    rc = md->pack(&m, &f);
    if (rc != MARV_OK) {
        printf("{\"op\":\"encode\",\"name\":\"%s\",\"status\":\"error\",\"code\":%d}\n", md->name,
               rc);
        return 2;
    }
    printf("{\"op\":\"encode\",\"name\":\"%s\",\"status\":\"ok\",\"id\":%u,\"len\":%u,"
           "\"hex\":\"",
           md->name, (unsigned)f.id, (unsigned)f.len);
    print_hex(&f);
    printf("\"}\n");
    return 0;
}

static int parse_hex_bytes(const char *s, uint8_t *out, size_t max, size_t *n)
{
    size_t len = strlen(s), i;
    if (len % 2u != 0u || len / 2u > max) {
        return -1;
    }
    for (i = 0u; i < len / 2u; ++i) {
        char b[3] = {s[2u * i], s[2u * i + 1u], '\0'};
        char *end = NULL;
        if (b[0] == '\0' || b[0] == '-' || b[0] == '+' || b[0] == ' ' || b[1] == ' ') {
            return -1;
        }
        out[i] = (uint8_t)strtoul(b, &end, 16);
        if (*end != '\0') {
            return -1;
        }
    }
    *n = len / 2u;
    return 0;
}

static const char *status_name(int rc)
{
    switch (rc) {
    case MARV_OK:
        return "ok";
    case MARV_PROTO_E_ID:
        return "bad_id";
    case MARV_PROTO_E_LEN:
        return "bad_len";
    case MARV_PROTO_E_CRC:
        return "bad_crc";
    default:
        return "error";
    }
}

static int cmd_decode(int argc, char **argv)
{
    char idbuf[16];
    const char *hex;
    const char *hash;
    char *end = NULL;
    unsigned long id;
    size_t n = 0u;
    marv_can_frame f;
    const marv_proto_frame_info *fi;
    const msgdef *md;
    any_msg m;
    int rc;
    if (argc == 1 && (hash = strchr(argv[0], '#')) != NULL) {
        const size_t il = (size_t)(hash - argv[0]);
        if (il == 0u || il >= sizeof idbuf) {
            print_error("decode", "bad identifier", argv[0]);
            return 2;
        }
        memcpy(idbuf, argv[0], il);
        idbuf[il] = '\0';
        hex = hash + 1;
    } else if (argc == 2) {
        (void)snprintf(idbuf, sizeof idbuf, "%s", argv[0]);
        hex = argv[1];
    } else {
        print_error("decode", "usage: decode ID#HEX | ID HEX", NULL);
        return 2;
    }
    errno = 0;
    id = strtoul(idbuf, &end, 16);
    if (errno != 0 || *end != '\0' || id > 0x7FFul) {
        print_error("decode", "bad identifier", idbuf);
        return 2;
    }
    memset(&f, 0, sizeof f);
    if (parse_hex_bytes(hex, f.data, 8u, &n) != 0) {
        print_error("decode", "bad hex payload (at most 8 bytes)", hex);
        return 2;
    }
    f.id = (uint32_t)id;
    f.len = (uint8_t)n;
    fi = marv_proto_frame_info_find(f.id);
    md = (fi != NULL) ? find_msg(fi->name) : NULL;
    if (md == NULL) {
        printf("{\"op\":\"decode\",\"id\":%lu,\"len\":%u,\"status\":\"unknown_id\"}\n", id,
               (unsigned)f.len);
        return 0;
    }
    memset(&m, 0, sizeof m);
    rc = md->unpack(&f, &m);
    printf("{\"op\":\"decode\",\"name\":\"%s\",\"id\":%lu,\"len\":%u,\"status\":\"%s\"",
           md->name, id, (unsigned)f.len, status_name(rc));
    if (rc == MARV_OK) {
        printf(",\"fields\":{");
        for (size_t k = 0u; k < md->n_fields; ++k) {
            printf("%s\"%s\":%lld", k ? "," : "", md->fields[k].name,
                   get_field(&m, &md->fields[k]));
        }
        if (fi->has_crc) {
            printf(",\"CRC\":%u", (unsigned)f.data[7]);
        }
        printf("}");
    }
    printf("}\n");
    return 0;
}

static int cmd_crc(int argc, char **argv)
{
    uint8_t buf[256];
    size_t n = 0u;
    if (argc != 1 || parse_hex_bytes(argv[0], buf, sizeof buf, &n) != 0) {
        print_error("crc", "usage: crc HEX (at most 256 bytes)", NULL);
        return 2;
    }
    printf("{\"op\":\"crc\",\"status\":\"ok\",\"crc\":%u}\n", (unsigned)marv_crc8_j1850(buf, n));
    return 0;
}

static int run(int argc, char **argv)
{
    if (argc < 1) {
        return -1;
    }
    if (strcmp(argv[0], "list") == 0 && argc == 1) {
        return cmd_list();
    }
    if (strcmp(argv[0], "encode") == 0) {
        return cmd_encode(argc - 1, argv + 1);
    }
    if (strcmp(argv[0], "decode") == 0) {
        return cmd_decode(argc - 1, argv + 1);
    }
    if (strcmp(argv[0], "crc") == 0) {
        return cmd_crc(argc - 1, argv + 1);
    }
    return -1;
}

static int batch(void)
{
    char line[4096];
    int failures = 0;
    while (fgets(line, sizeof line, stdin) != NULL) {
        char *args[64];
        int n = 0, rc;
        char *save = NULL;
        char *tok = strtok_r(line, " \t\r\n", &save);
        while (tok != NULL && n < 64) {
            args[n++] = tok;
            tok = strtok_r(NULL, " \t\r\n", &save);
        }
        if (n == 0) {
            continue;
        }
        rc = run(n, args);
        if (rc < 0) {
            print_error("?", "unknown command", args[0]);
        }
        if (rc != 0 && failures < 100) {
            ++failures;
        }
        fflush(stdout);
    }
    return failures;
}

int main(int argc, char **argv)
{
    int rc;
    if (argc == 2 && strcmp(argv[1], "-") == 0) {
        return batch();
    }
    rc = run(argc - 1, argv + 1);
    if (rc < 0) {
        fprintf(stderr,
                "usage: marv_codec list | encode NAME [Field=VALUE ...] | decode ID#HEX | "
                "decode ID HEX | crc HEX | -\n");
        return 2;
    }
    return rc;
}
