/* Strict RFC 8259 JSON parser: recursive descent, the tree in the caller's arena (no heap).
 * See marv_mission/json.h. */
#include "marv_mission/json.h"

#include <locale.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h> /* strtod */
#include <string.h>

typedef struct {
    const unsigned char *s;
    size_t len;
    size_t pos;
    int line, col;
    int depth;
    marv_json_error *err;
    int failed;
    marv_arena *a;
} parser;

/* The alignments of what the parser allocates (C99 has no alignof): the members are read
 * through offsetof below, which cppcheck does not count as a use (unusedStructMember). */
typedef struct {
    /* cppcheck-suppress unusedStructMember */
    char c;
    /* cppcheck-suppress unusedStructMember */
    marv_json_value *p;
} align_ptr;
typedef struct {
    /* cppcheck-suppress unusedStructMember */
    char c;
    /* cppcheck-suppress unusedStructMember */
    marv_json_value v;
} align_value;
typedef struct {
    /* cppcheck-suppress unusedStructMember */
    char c;
    /* cppcheck-suppress unusedStructMember */
    marv_json_member m;
} align_member;
#define ALIGN_PTR offsetof(align_ptr, p)
#define ALIGN_VALUE offsetof(align_value, v)
#define ALIGN_MEMBER offsetof(align_member, m)

/* A string being decoded: the last bottom block of the arena, grown in place (len bytes and
 * a NUL). Nothing else is allocated at the bottom while it grows. */
typedef struct {
    char *buf;
    size_t len;
} sbuf;

static void fail_at(parser *p, int line, int col, size_t offset, const char *fmt, ...)
{
    if (p->failed) {
        return;
    }
    p->failed = 1;
    if (p->err != NULL) {
        va_list ap;
        p->err->line = line;
        p->err->col = col;
        p->err->offset = offset;
        va_start(ap, fmt);
        /* ap is started just above (or by the caller, which passes it on started);
         * clang-analyzer 14 loses the va_start across the call (a false positive) */
        /* NOLINTNEXTLINE(clang-analyzer-valist.Uninitialized) */
        (void)vsnprintf(p->err->message, sizeof(p->err->message), fmt, ap);
        va_end(ap);
    }
}

#define FAIL(p, ...) fail_at((p), (p)->line, (p)->col, (p)->pos, __VA_ARGS__)

static void oom(parser *p)
{
    if (p->failed) {
        return;
    }
    fail_at(p, 0, 0, p->pos, "too large: needs more than %lu bytes of parser memory",
            (unsigned long)(p->a != NULL ? p->a->cap : 0u));
    if (p->err != NULL) {
        p->err->out_of_memory = 1;
    }
}

static int at_end(const parser *p) { return p->pos >= p->len; }

static int peek(const parser *p) { return at_end(p) ? -1 : (int)p->s[p->pos]; }

/* Advance one byte keeping line/column (columns count characters, not continuation bytes). */
static void advance(parser *p)
{
    unsigned char c;
    if (at_end(p)) {
        return;
    }
    c = p->s[p->pos++];
    if (c == '\n') {
        p->line++;
        p->col = 1;
    } else if ((c & 0xC0u) != 0x80u) {
        p->col++;
    }
}

static void skip_ws(parser *p)
{
    while (!at_end(p)) {
        int c = peek(p);
        if (c == ' ' || c == '\t' || c == '\n' || c == '\r') {
            advance(p);
        } else {
            break;
        }
    }
}

/* Description of the current character for messages. */
static void describe(const parser *p, char *out, size_t n)
{
    int c = peek(p);
    if (c < 0) {
        (void)snprintf(out, n, "end of input");
    } else if (c >= 0x20 && c < 0x7F) {
        (void)snprintf(out, n, "'%c'", (char)c);
    } else {
        (void)snprintf(out, n, "byte 0x%02X", (unsigned)c);
    }
}

static void fail_unexpected(parser *p, const char *expected)
{
    char d[32];
    describe(p, d, sizeof(d));
    if (peek(p) < 0) {
        FAIL(p, "unexpected end of input, expected %s", expected);
    } else {
        FAIL(p, "unexpected %s, expected %s", d, expected);
    }
}

/* Starts an empty string (its NUL) as the last bottom block. */
static int sbuf_start(parser *p, sbuf *b)
{
    b->buf = (char *)marv_arena_alloc(p->a, 1u, 1u);
    b->len = 0u;
    if (b->buf == NULL) {
        return -1;
    }
    b->buf[0] = '\0';
    return 0;
}

static int sbuf_put(parser *p, sbuf *b, const char *data, size_t n)
{
    if (marv_arena_resize_last(p->a, b->buf, b->len + 1u, b->len + n + 1u) != 0) {
        return -1;
    }
    memcpy(b->buf + b->len, data, n);
    b->len += n;
    b->buf[b->len] = '\0';
    return 0;
}

static int put_utf8(parser *p, sbuf *b, unsigned long cp)
{
    char out[4];
    size_t n;
    if (cp < 0x80ul) {
        out[0] = (char)cp;
        n = 1;
    } else if (cp < 0x800ul) {
        out[0] = (char)(0xC0ul | (cp >> 6));
        out[1] = (char)(0x80ul | (cp & 0x3Ful));
        n = 2;
    } else if (cp < 0x10000ul) {
        out[0] = (char)(0xE0ul | (cp >> 12));
        out[1] = (char)(0x80ul | ((cp >> 6) & 0x3Ful));
        out[2] = (char)(0x80ul | (cp & 0x3Ful));
        n = 3;
    } else {
        out[0] = (char)(0xF0ul | (cp >> 18));
        out[1] = (char)(0x80ul | ((cp >> 12) & 0x3Ful));
        out[2] = (char)(0x80ul | ((cp >> 6) & 0x3Ful));
        out[3] = (char)(0x80ul | (cp & 0x3Ful));
        n = 4;
    }
    return sbuf_put(p, b, out, n);
}

static int hexval(int c)
{
    if (c >= '0' && c <= '9') {
        return c - '0';
    }
    if (c >= 'a' && c <= 'f') {
        return c - 'a' + 10;
    }
    if (c >= 'A' && c <= 'F') {
        return c - 'A' + 10;
    }
    return -1;
}

/* Read 4 hex digits after "\u"; returns code unit or -1 (error set). */
static long read_hex4(parser *p)
{
    long v = 0;
    int i;
    for (i = 0; i < 4; ++i) {
        int h = hexval(peek(p));
        if (h < 0) {
            fail_unexpected(p, "4 hex digits after \\u");
            return -1;
        }
        v = v * 16 + h;
        advance(p);
    }
    return v;
}

/* Length of a valid UTF-8 sequence at pos (>= 2 bytes), or 0 if invalid. */
static size_t utf8_seq(const parser *p)
{
    const unsigned char *s = p->s + p->pos;
    size_t left = p->len - p->pos;
    unsigned c = s[0];
    size_t n, i;
    unsigned lo = 0x80u, hi = 0xBFu;
    if (c >= 0xC2u && c <= 0xDFu) {
        n = 2;
    } else if (c >= 0xE0u && c <= 0xEFu) {
        n = 3;
        if (c == 0xE0u) {
            lo = 0xA0u;
        } else if (c == 0xEDu) {
            hi = 0x9Fu; /* no UTF-16 surrogates */
        }
    } else if (c >= 0xF0u && c <= 0xF4u) {
        n = 4;
        if (c == 0xF0u) {
            lo = 0x90u;
        } else if (c == 0xF4u) {
            hi = 0x8Fu;
        }
    } else {
        return 0;
    }
    if (left < n) {
        return 0;
    }
    if (s[1] < lo || s[1] > hi) {
        return 0;
    }
    for (i = 2; i < n; ++i) {
        if (s[i] < 0x80u || s[i] > 0xBFu) {
            return 0;
        }
    }
    return n;
}

/* Parses a string starting at '"' into the arena; returns the decoded text (len in *out_len),
 * or NULL with the error set (a syntax error, or out of memory). */
static char *parse_string_raw(parser *p, size_t *out_len)
{
    sbuf b;
    int sline = p->line, scol = p->col;
    size_t spos = p->pos;
    advance(p); /* opening quote */
    if (sbuf_start(p, &b) != 0) {
        oom(p);
        return NULL;
    }
    for (;;) {
        int c = peek(p);
        if (c < 0) {
            fail_at(p, sline, scol, spos, "unterminated string");
            return NULL;
        }
        if (c == '"') {
            advance(p);
            break;
        }
        if (c < 0x20) {
            FAIL(p, "control character 0x%02X in string (must be escaped)", (unsigned)c);
            return NULL;
        }
        if (c == '\\') {
            int e;
            char ch = 0;
            int esc_line = p->line, esc_col = p->col;
            size_t esc_pos = p->pos;
            advance(p);
            e = peek(p);
            switch (e) {
            case '"': ch = '"'; break;
            case '\\': ch = '\\'; break;
            case '/': ch = '/'; break;
            case 'b': ch = '\b'; break;
            case 'f': ch = '\f'; break;
            case 'n': ch = '\n'; break;
            case 'r': ch = '\r'; break;
            case 't': ch = '\t'; break;
            case 'u': {
                long cu;
                unsigned long cp;
                advance(p);
                cu = read_hex4(p);
                if (cu < 0) {
                    return NULL;
                }
                if (cu >= 0xDC00 && cu <= 0xDFFF) {
                    fail_at(p, esc_line, esc_col, esc_pos,
                            "invalid \\u escape: unpaired low surrogate");
                    return NULL;
                }
                if (cu >= 0xD800 && cu <= 0xDBFF) {
                    if (p->len - p->pos < 2 || p->s[p->pos] != '\\' ||
                        p->s[p->pos + 1] != 'u') {
                        fail_at(p, esc_line, esc_col, esc_pos,
                                "invalid \\u escape: unpaired high surrogate");
                        return NULL;
                    }
                    advance(p);
                    advance(p);
                    const long lo = read_hex4(p);
                    if (lo < 0) {
                        return NULL;
                    }
                    if (lo < 0xDC00 || lo > 0xDFFF) {
                        fail_at(p, esc_line, esc_col, esc_pos,
                                "invalid \\u escape: unpaired high surrogate");
                        return NULL;
                    }
                    cp = 0x10000ul + (((unsigned long)cu - 0xD800ul) << 10) +
                         ((unsigned long)lo - 0xDC00ul);
                } else {
                    cp = (unsigned long)cu;
                }
                if (put_utf8(p, &b, cp) != 0) {
                    oom(p);
                    return NULL;
                }
                continue;
            }
            default:
                if (e < 0) {
                    fail_at(p, sline, scol, spos, "unterminated string");
                } else {
                    fail_at(p, esc_line, esc_col, esc_pos, "invalid escape sequence");
                }
                return NULL;
            }
            advance(p);
            if (sbuf_put(p, &b, &ch, 1) != 0) {
                oom(p);
                return NULL;
            }
            continue;
        }
        if (c < 0x80) {
            /* a run of plain characters at once */
            size_t start = p->pos, n;
            while (!at_end(p) && p->s[p->pos] >= 0x20u && p->s[p->pos] < 0x80u &&
                   p->s[p->pos] != '"' && p->s[p->pos] != '\\') {
                advance(p);
            }
            n = p->pos - start;
            if (sbuf_put(p, &b, (const char *)(p->s + start), n) != 0) {
                oom(p);
                return NULL;
            }
        } else {
            size_t n = utf8_seq(p), i;
            if (n == 0) {
                FAIL(p, "invalid UTF-8 in string");
                return NULL;
            }
            if (sbuf_put(p, &b, (const char *)(p->s + p->pos), n) != 0) {
                oom(p);
                return NULL;
            }
            for (i = 0; i < n; ++i) {
                advance(p);
            }
        }
    }
    *out_len = b.len;
    return b.buf;
}

static int is_digit(int c) { return c >= '0' && c <= '9'; }

static marv_json_value *new_value(parser *p, marv_json_type t, int line, int col)
{
    marv_json_value *v = (marv_json_value *)marv_arena_alloc(p->a, sizeof(*v), ALIGN_VALUE);
    if (v == NULL) {
        oom(p);
        return NULL;
    }
    memset(v, 0, sizeof(*v));
    v->type = t;
    v->line = line;
    v->col = col;
    return v;
}

static marv_json_value *parse_number(parser *p)
{
    int line = p->line, col = p->col;
    size_t start = p->pos, n, top = marv_arena_top_mark(p->a);
    char small[64];
    char *buf;
    double d;
    char *end = NULL;
    marv_json_value *v;
    if (peek(p) == '-') {
        advance(p);
    }
    if (peek(p) == '0') {
        advance(p);
        if (is_digit(peek(p))) {
            fail_at(p, line, col, start, "leading zeros are not allowed in numbers");
            return NULL;
        }
    } else if (is_digit(peek(p))) {
        while (is_digit(peek(p))) {
            advance(p);
        }
    } else {
        fail_unexpected(p, "a digit");
        return NULL;
    }
    if (peek(p) == '.') {
        advance(p);
        if (!is_digit(peek(p))) {
            fail_unexpected(p, "a digit after the decimal point");
            return NULL;
        }
        while (is_digit(peek(p))) {
            advance(p);
        }
    }
    if (peek(p) == 'e' || peek(p) == 'E') {
        advance(p);
        if (peek(p) == '+' || peek(p) == '-') {
            advance(p);
        }
        if (!is_digit(peek(p))) {
            fail_unexpected(p, "a digit in the exponent");
            return NULL;
        }
        while (is_digit(peek(p))) {
            advance(p);
        }
    }
    n = p->pos - start;
    if (n < sizeof(small)) {
        buf = small;
    } else {
        /* a long number: a NUL-terminated copy for strtod on the top stack, given back below */
        buf = (char *)marv_arena_alloc_top(p->a, n + 1u, 1u);
        if (buf == NULL) {
            oom(p);
            return NULL;
        }
    }
    memcpy(buf, p->s + start, n);
    buf[n] = '\0';
    d = strtod(buf, &end);
    if (end != buf + n) {
        /* A locale with another decimal point: the grammar is already checked, so swap it. */
        const struct lconv *lc = localeconv();
        char *dot = strchr(buf, '.');
        if (dot != NULL && lc != NULL && lc->decimal_point != NULL &&
            lc->decimal_point[0] != '\0' && lc->decimal_point[1] == '\0') {
            *dot = lc->decimal_point[0];
            d = strtod(buf, &end);
        }
    }
    marv_arena_release_top(p->a, top);
    if (!isfinite(d)) {
        fail_at(p, line, col, start, "number out of range");
        return NULL;
    }
    v = new_value(p, MARV_JSON_NUMBER, line, col);
    if (v == NULL) {
        return NULL;
    }
    v->u.number = d;
    return v;
}

static marv_json_value *parse_value(parser *p);

/* The elements of an array or object being parsed wait on the arena's top stack, one slot per
 * element, the first at the highest address: a nested container pushes above them and gives
 * its slots back before the next element, so an open container's slots stay contiguous. When
 * the container ends, its slots are copied to one bottom block in document order. */
typedef struct {
    size_t mark;          /* the top stack's mark before the first slot */
    unsigned char *first; /* the first slot (NULL until there is one) */
    size_t size;          /* slot size */
    size_t align;
    size_t count;
} pending;

static void pending_init(pending *q, const parser *p, size_t size, size_t align)
{
    q->mark = marv_arena_top_mark(p->a);
    q->first = NULL;
    q->size = size;
    q->align = align;
    q->count = 0u;
}

/* Slot i (0 = the first element). */
static void *pending_slot(const pending *q, size_t i) { return q->first - i * q->size; }

/* A new slot for the next element, or NULL (error set). */
static void *pending_push(parser *p, pending *q)
{
    unsigned char *s = (unsigned char *)marv_arena_alloc_top(p->a, q->size, q->align);
    if (s == NULL) {
        oom(p);
        return NULL;
    }
    if (q->first == NULL) {
        q->first = s;
    } else if (s > q->first || (size_t)(q->first - s) != q->count * q->size) {
        FAIL(p, "internal: parser scratch not contiguous");
        return NULL;
    }
    q->count++;
    return s;
}

/* Copies the slots to a bottom block in document order (NULL when empty), gives them back. */
static int pending_finish(parser *p, pending *q, void **out)
{
    unsigned char *dst;
    *out = NULL;
    if (q->count > 0u) {
        dst = (unsigned char *)marv_arena_alloc(p->a, q->count * q->size, q->align);
        if (dst == NULL) {
            oom(p);
            return -1;
        }
        for (size_t i = 0; i < q->count; ++i) {
            memcpy(dst + i * q->size, pending_slot(q, i), q->size);
        }
        *out = dst;
    }
    marv_arena_release_top(p->a, q->mark);
    return 0;
}

/* A JSON value nests; parse_value bounds the depth at MARV_JSON_MAX_DEPTH levels (a deeper
 * document is an error), so the recursion and the stack are bounded. */
/* NOLINTNEXTLINE(misc-no-recursion) */
static marv_json_value *parse_array(parser *p)
{
    marv_json_value *arr = new_value(p, MARV_JSON_ARRAY, p->line, p->col);
    pending q;
    void *items = NULL;
    if (arr == NULL) {
        return NULL;
    }
    pending_init(&q, p, sizeof(marv_json_value *), ALIGN_PTR);
    advance(p); /* [ */
    skip_ws(p);
    if (peek(p) == ']') {
        advance(p);
        return arr;
    }
    for (;;) {
        marv_json_value *item;
        marv_json_value **slot;
        skip_ws(p);
        if (peek(p) == ']') {
            FAIL(p, "trailing comma before ']'");
            return NULL;
        }
        item = parse_value(p);
        if (item == NULL) {
            return NULL;
        }
        slot = (marv_json_value **)pending_push(p, &q);
        if (slot == NULL) {
            return NULL;
        }
        *slot = item;
        skip_ws(p);
        if (peek(p) == ',') {
            advance(p);
            continue;
        }
        if (peek(p) == ']') {
            advance(p);
            if (pending_finish(p, &q, &items) != 0) {
                return NULL;
            }
            arr->u.array.items = (marv_json_value **)items;
            arr->u.array.count = q.count;
            return arr;
        }
        fail_unexpected(p, "',' or ']'");
        return NULL;
    }
}

/* A JSON value nests; parse_value bounds the depth at MARV_JSON_MAX_DEPTH levels (a deeper
 * document is an error), so the recursion and the stack are bounded. */
/* NOLINTNEXTLINE(misc-no-recursion) */
static marv_json_value *parse_object(parser *p)
{
    marv_json_value *obj = new_value(p, MARV_JSON_OBJECT, p->line, p->col);
    pending q;
    void *members = NULL;
    if (obj == NULL) {
        return NULL;
    }
    pending_init(&q, p, sizeof(marv_json_member), ALIGN_MEMBER);
    advance(p); /* { */
    skip_ws(p);
    if (peek(p) == '}') {
        advance(p);
        return obj;
    }
    for (;;) {
        marv_json_member m;
        marv_json_member *slot;
        skip_ws(p);
        if (peek(p) == '}') {
            FAIL(p, "trailing comma before '}'");
            return NULL;
        }
        if (peek(p) != '"') {
            fail_unexpected(p, "a string key");
            return NULL;
        }
        m.line = p->line;
        m.col = p->col;
        m.value = NULL;
        {
            size_t kpos = p->pos;
            m.key = parse_string_raw(p, &m.key_len);
            if (m.key == NULL) {
                return NULL;
            }
            for (size_t i = 0; i < q.count; ++i) {
                const marv_json_member *o = (const marv_json_member *)pending_slot(&q, i);
                if (o->key_len == m.key_len && memcmp(o->key, m.key, m.key_len) == 0) {
                    fail_at(p, m.line, m.col, kpos, "duplicate key \"%.60s\"", m.key);
                    return NULL;
                }
            }
        }
        skip_ws(p);
        if (peek(p) != ':') {
            fail_unexpected(p, "':' after object key");
            return NULL;
        }
        advance(p);
        skip_ws(p);
        m.value = parse_value(p);
        if (m.value == NULL) {
            return NULL;
        }
        slot = (marv_json_member *)pending_push(p, &q);
        if (slot == NULL) {
            return NULL;
        }
        *slot = m;
        skip_ws(p);
        if (peek(p) == ',') {
            advance(p);
            continue;
        }
        if (peek(p) == '}') {
            advance(p);
            if (pending_finish(p, &q, &members) != 0) {
                return NULL;
            }
            obj->u.object.members = (marv_json_member *)members;
            obj->u.object.count = q.count;
            return obj;
        }
        fail_unexpected(p, "',' or '}'");
        return NULL;
    }
}

static marv_json_value *parse_literal(parser *p, const char *word, marv_json_type t, int b)
{
    int line = p->line, col = p->col;
    size_t start = p->pos;
    size_t n = strlen(word), i;
    marv_json_value *v;
    for (i = 0; i < n; ++i) {
        if (peek(p) != (unsigned char)word[i]) {
            fail_at(p, line, col, start, "invalid literal (expected '%s')", word);
            return NULL;
        }
        advance(p);
    }
    v = new_value(p, t, line, col);
    if (v != NULL && t == MARV_JSON_BOOL) {
        v->u.boolean = b;
    }
    return v;
}

/* A JSON value nests; parse_value bounds the depth at MARV_JSON_MAX_DEPTH levels (a deeper
 * document is an error), so the recursion and the stack are bounded. */
/* NOLINTNEXTLINE(misc-no-recursion) */
static marv_json_value *parse_value(parser *p)
{
    int c;
    marv_json_value *v = NULL;
    skip_ws(p);
    c = peek(p);
    if (c == '{' || c == '[') {
        if (p->depth >= MARV_JSON_MAX_DEPTH) {
            FAIL(p, "nesting deeper than %d levels", MARV_JSON_MAX_DEPTH);
            return NULL;
        }
        p->depth++;
        v = c == '{' ? parse_object(p) : parse_array(p);
        p->depth--;
        return v;
    }
    if (c == '"') {
        int line = p->line, col = p->col;
        size_t len = 0;
        char *s = parse_string_raw(p, &len);
        if (s == NULL) {
            return NULL;
        }
        v = new_value(p, MARV_JSON_STRING, line, col);
        if (v == NULL) {
            return NULL;
        }
        v->u.string.s = s;
        v->u.string.len = len;
        return v;
    }
    if (c == '-' || is_digit(c)) {
        return parse_number(p);
    }
    if (c == 't') {
        return parse_literal(p, "true", MARV_JSON_BOOL, 1);
    }
    if (c == 'f') {
        return parse_literal(p, "false", MARV_JSON_BOOL, 0);
    }
    if (c == 'n') {
        return parse_literal(p, "null", MARV_JSON_NULL, 0);
    }
    fail_unexpected(p, "a JSON value");
    return NULL;
}

static marv_json_value *parse_document(parser *p)
{
    marv_json_value *root;
    if (p->len >= 3 && p->s[0] == 0xEFu && p->s[1] == 0xBBu && p->s[2] == 0xBFu) {
        FAIL(p, "byte order mark is not allowed");
        return NULL;
    }
    skip_ws(p);
    if (at_end(p)) {
        FAIL(p, "empty input, expected a JSON value");
        return NULL;
    }
    root = parse_value(p);
    if (root == NULL) {
        return NULL;
    }
    skip_ws(p);
    if (!at_end(p)) {
        char d[32];
        describe(p, d, sizeof(d));
        FAIL(p, "unexpected %s after the JSON value", d);
        return NULL;
    }
    return root;
}

marv_json_value *marv_json_parse(const char *text, size_t len, marv_arena *arena,
                                 marv_json_error *err)
{
    parser p;
    marv_arena none;
    marv_json_value *root;
    size_t mark, top;
    memset(&p, 0, sizeof(p));
    p.s = (const unsigned char *)text;
    p.len = text != NULL ? len : 0;
    p.line = 1;
    p.col = 1;
    p.err = err;
    if (arena == NULL) {
        marv_arena_init(&none, NULL, 0u); /* every allocation fails: out of memory */
        arena = &none;
    }
    p.a = arena;
    if (err != NULL) {
        memset(err, 0, sizeof(*err));
    }
    mark = marv_arena_mark(arena);
    top = marv_arena_top_mark(arena);
    root = parse_document(&p);
    /* the top stack is empty again after a success; after a failure all is given back */
    marv_arena_release_top(arena, top);
    if (root == NULL) {
        marv_arena_release(arena, mark);
    }
    return root;
}

const marv_json_value *marv_json_get(const marv_json_value *obj, const char *key)
{
    size_t i, n;
    if (obj == NULL || key == NULL || obj->type != MARV_JSON_OBJECT) {
        return NULL;
    }
    n = strlen(key);
    for (i = 0; i < obj->u.object.count; ++i) {
        const marv_json_member *m = &obj->u.object.members[i];
        if (m->key_len == n && memcmp(m->key, key, n) == 0) {
            return m->value;
        }
    }
    return NULL;
}

const char *marv_json_type_name(marv_json_type t)
{
    switch (t) {
    case MARV_JSON_NULL: return "null";
    case MARV_JSON_BOOL: return "boolean";
    case MARV_JSON_NUMBER: return "number";
    case MARV_JSON_STRING: return "string";
    case MARV_JSON_ARRAY: return "array";
    case MARV_JSON_OBJECT: return "object";
    default: return "unknown";
    }
}
