/* Strict RFC 8259 parser: accepted documents decode to the expected values; rejected ones
 * report the right line:column. Its memory: the arena (alignment, exhaustion, high-water
 * mark), and the parser in an arena too small at every size (a clean out-of-memory error,
 * never a crash or a partial tree; run under the asan preset too). */
#include <check.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "marv_mission/arena.h"
#include "marv_mission/json.h"

/* The tests' parser memory (each test runs in a process of its own: CK_FORK). */
static unsigned char test_mem[1u << 16];
static marv_arena test_arena;

static marv_json_value *parse(const char *s, marv_json_error *e)
{
    marv_arena_init(&test_arena, test_mem, sizeof(test_mem));
    return marv_json_parse(s, strlen(s), &test_arena, e);
}

/* Parse must fail at line:col with a message containing `part`. */
static void reject(const char *text, int line, int col, const char *part)
{
    marv_json_error e;
    marv_json_value *v = parse(text, &e);
    ck_assert_msg(v == NULL, "accepted: %s", text);
    ck_assert_msg(e.line == line && e.col == col, "%s: got %d:%d (%s), want %d:%d", text,
                  e.line, e.col, e.message, line, col);
    ck_assert_msg(strstr(e.message, part) != NULL, "%s: message '%s' lacks '%s'", text,
                  e.message, part);
}

START_TEST(test_accept_scalars)
{
    marv_json_error e;
    marv_json_value *v;
    v = parse("true", &e);
    ck_assert_ptr_nonnull(v);
    ck_assert_int_eq(v->type, MARV_JSON_BOOL);
    ck_assert_int_eq(v->u.boolean, 1);
    v = parse(" \t\r\n false \n", &e);
    ck_assert_int_eq(v->u.boolean, 0);
    v = parse("null", &e);
    ck_assert_int_eq(v->type, MARV_JSON_NULL);
    v = parse("-0", &e);
    ck_assert_int_eq(v->type, MARV_JSON_NUMBER);
    ck_assert_double_eq(v->u.number, 0.0);
}
END_TEST

START_TEST(test_accept_numbers)
{
    static const struct {
        const char *text;
        double value;
    } cases[] = {{"0", 0.0},       {"-1", -1.0},       {"12.5", 12.5},    {"1e3", 1000.0},
                 {"1E+2", 100.0},  {"2.5e-3", 0.0025}, {"-0.35", -0.35},  {"90", 90.0},
                 {"1e-400", 0.0},  {"123456789012345678901234567890", 1.2345678901234568e29}};
    size_t i;
    for (i = 0; i < sizeof(cases) / sizeof(cases[0]); ++i) {
        marv_json_error e;
        marv_json_value *v = parse(cases[i].text, &e);
        ck_assert_msg(v != NULL, "%s: %s", cases[i].text, e.message);
        ck_assert_int_eq(v->type, MARV_JSON_NUMBER);
        ck_assert_double_eq_tol(v->u.number, cases[i].value, 1e-12 * (1.0 + fabs(cases[i].value)));
    }
}
END_TEST

START_TEST(test_accept_strings_and_escapes)
{
    marv_json_error e;
    marv_json_value *v;
    v = parse("\"a\\\"b\\\\c\\/d\\b\\f\\n\\r\\t\"", &e);
    ck_assert_ptr_nonnull(v);
    ck_assert_str_eq(v->u.string.s, "a\"b\\c/d\b\f\n\r\t");
    ck_assert_uint_eq(v->u.string.len, 12);
    v = parse("\"\\u00e9\\u20AC\"", &e); /* e-acute, euro sign */
    ck_assert_str_eq(v->u.string.s, "\xC3\xA9\xE2\x82\xAC");
    v = parse("\"\\ud83d\\ude00\"", &e); /* U+1F600 via surrogate pair */
    ck_assert_str_eq(v->u.string.s, "\xF0\x9F\x98\x80");
    v = parse("\"a\\u0000b\"", &e);
    ck_assert_uint_eq(v->u.string.len, 3);
    ck_assert_int_eq(memcmp(v->u.string.s, "a\0b", 3), 0);
    v = parse("\"gr\xC3\xBC\xC3\x9F \xE2\x82\xAC \xF0\x9F\x98\x80\"", &e); /* raw UTF-8 */
    ck_assert_ptr_nonnull(v);
    ck_assert_uint_eq(v->u.string.len, 15);
}
END_TEST

START_TEST(test_accept_structures)
{
    marv_json_error e;
    const char *text = "{\"a\": [1, 2, {\"b\": null}], \"c\": {}, \"d\": [], \"e\": \"x\"}";
    marv_json_value *v = parse(text, &e);
    const marv_json_value *a, *b;
    ck_assert_ptr_nonnull(v);
    ck_assert_int_eq(v->type, MARV_JSON_OBJECT);
    ck_assert_uint_eq(v->u.object.count, 4);
    ck_assert_str_eq(v->u.object.members[0].key, "a"); /* document order */
    ck_assert_str_eq(v->u.object.members[3].key, "e");
    a = marv_json_get(v, "a");
    ck_assert_int_eq(a->type, MARV_JSON_ARRAY);
    ck_assert_uint_eq(a->u.array.count, 3);
    ck_assert_double_eq(a->u.array.items[1]->u.number, 2.0);
    b = marv_json_get(a->u.array.items[2], "b");
    ck_assert_int_eq(b->type, MARV_JSON_NULL);
    ck_assert_uint_eq(marv_json_get(v, "c")->u.object.count, 0);
    ck_assert_uint_eq(marv_json_get(v, "d")->u.array.count, 0);
    ck_assert_ptr_null(marv_json_get(v, "zz"));
    ck_assert_ptr_null(marv_json_get(a, "a"));
    /* positions of values */
    ck_assert_int_eq(a->line, 1);
    ck_assert_int_eq(a->col, 7);
}
END_TEST

START_TEST(test_accept_deep_nesting_limit)
{
    char buf[2 * MARV_JSON_MAX_DEPTH + 8];
    marv_json_error e;
    marv_json_value *v;
    int i;
    for (i = 0; i < MARV_JSON_MAX_DEPTH; ++i) {
        buf[i] = '[';
        buf[MARV_JSON_MAX_DEPTH + i] = ']';
    }
    buf[2 * MARV_JSON_MAX_DEPTH] = '\0';
    v = parse(buf, &e);
    ck_assert_ptr_nonnull(v);
    /* one more level is refused at the innermost '[' */
    {
        char deep[2 * MARV_JSON_MAX_DEPTH + 8];
        for (i = 0; i <= MARV_JSON_MAX_DEPTH; ++i) {
            deep[i] = '[';
            deep[MARV_JSON_MAX_DEPTH + 1 + i] = ']';
        }
        deep[2 * MARV_JSON_MAX_DEPTH + 2] = '\0';
        reject(deep, 1, MARV_JSON_MAX_DEPTH + 1, "nesting");
    }
}
END_TEST

START_TEST(test_reject_grammar)
{
    reject("", 1, 1, "empty");
    reject("   \n  ", 2, 3, "empty");
    reject("[1, 2,]", 1, 7, "trailing comma");
    reject("{\"a\": 1,}", 1, 9, "trailing comma");
    reject("[1 2]", 1, 4, "expected ',' or ']'");
    reject("{\"a\" 1}", 1, 6, "':'");
    reject("{a: 1}", 1, 2, "string key");
    reject("{'a': 1}", 1, 2, "string key");
    reject("[1] [2]", 1, 5, "after the JSON value");
    reject("tru", 1, 1, "invalid literal");
    reject("nul", 1, 1, "invalid literal");
    reject("True", 1, 1, "expected a JSON value");
    reject("NaN", 1, 1, "expected a JSON value");
    reject("Infinity", 1, 1, "expected a JSON value");
    reject("[-Infinity]", 1, 3, "digit");
    reject("// c\n1", 1, 1, "expected a JSON value");
    reject("[1 /* c */]", 1, 4, "expected ',' or ']'");
    reject("{\"a\":1 \"b\":2}", 1, 8, "',' or '}'");
    reject("[", 1, 2, "end of input");
    reject("{\"a\":", 1, 6, "end of input");
    reject("\xEF\xBB\xBF{}", 1, 1, "byte order mark");
    reject("\x01", 1, 1, "byte 0x01");
}
END_TEST

START_TEST(test_reject_numbers)
{
    reject("01", 1, 1, "leading zeros");
    reject("[-012]", 1, 2, "leading zeros");
    reject("1.", 1, 3, "decimal point");
    reject(".5", 1, 1, "expected a JSON value");
    reject("+1", 1, 1, "expected a JSON value");
    reject("1e", 1, 3, "exponent");
    reject("1e+", 1, 4, "exponent");
    reject("-", 1, 2, "digit");
    reject("0x10", 1, 2, "after the JSON value");
    reject("1e400", 1, 1, "out of range");
    reject("[1, -1e999]", 1, 5, "out of range");
}
END_TEST

START_TEST(test_reject_strings)
{
    reject("\"abc", 1, 1, "unterminated string");
    reject("[\"a\", \"b]", 1, 7, "unterminated string");
    reject("\"a\tb\"", 1, 3, "control character");
    reject("\"a\nb\"", 1, 3, "control character");
    reject("\"\\x41\"", 1, 2, "invalid escape");
    reject("\"\\u12G4\"", 1, 6, "hex digits");
    reject("\"\\ud800\"", 1, 2, "unpaired high surrogate");
    reject("\"\\ud800\\u0041\"", 1, 2, "unpaired high surrogate");
    reject("\"\\udc00\"", 1, 2, "unpaired low surrogate");
    reject("\"\xC3\"", 1, 2, "invalid UTF-8");
    reject("\"\xC0\xAF\"", 1, 2, "invalid UTF-8");          /* overlong '/' */
    reject("\"\xED\xA0\x80\"", 1, 2, "invalid UTF-8");      /* encoded surrogate */
    reject("\"\xF4\x90\x80\x80\"", 1, 2, "invalid UTF-8");  /* > U+10FFFF */
    reject("\"\xFF\"", 1, 2, "invalid UTF-8");
}
END_TEST

START_TEST(test_reject_duplicate_keys)
{
    reject("{\"a\": 1, \"a\": 2}", 1, 10, "duplicate key \"a\"");
    reject("{\"x\": {\"k\": 1,\n  \"k\": [1]}}", 2, 3, "duplicate key \"k\"");
    /* escapes are decoded before comparing */
    reject("{\"ab\": 1, \"a\\u0062\": 2}", 1, 11, "duplicate key");
    /* same key in different objects is fine */
    {
        marv_json_error e;
        marv_json_value *v = parse("[{\"a\":1},{\"a\":2}]", &e);
        ck_assert_ptr_nonnull(v);
    }
}
END_TEST

/* Line and column on a multi-line document; columns count characters, not bytes. */
START_TEST(test_positions_multiline)
{
    reject("{\n  \"name\": \"x\",\n  \"speed\": -.35\n}", 3, 13, "digit");
    reject("{\n  \"a\": [1,\n        2,\n        ]\n}", 4, 9, "trailing comma");
    reject("{\r\n  \"a\": tru\r\n}", 2, 8, "invalid literal");
    reject("[\"\xC3\xA9\xC3\xA9\", x]", 1, 8, "expected a JSON value"); /* 2-byte chars */
}
END_TEST

START_TEST(test_not_nul_terminated)
{
    const char buf[] = {'[', '1', ']', 'x'};
    marv_json_error e;
    marv_json_value *v;
    marv_arena_init(&test_arena, test_mem, sizeof(test_mem));
    v = marv_json_parse(buf, 3, &test_arena, &e);
    ck_assert_ptr_nonnull(v);
    ck_assert_uint_eq(v->u.array.count, 1);
    v = marv_json_parse("12345", 2, &test_arena, &e);
    ck_assert_double_eq(v->u.number, 12.0);
    ck_assert_ptr_null(marv_json_parse(NULL, 0, &test_arena, &e));
    ck_assert_ptr_null(marv_json_parse("1 2", 3, &test_arena, NULL)); /* err may be NULL */
}
END_TEST

/* ------------------------------------------------------------------------------------------ */
/* The arena                                                                                  */

START_TEST(test_arena_alignment)
{
    static unsigned char buf[2048]; /* room for the worst padding at every step */
    marv_arena a;
    size_t align;
    marv_arena_init(&a, buf + 1, sizeof(buf) - 1); /* an odd base: alignment is by address */
    for (align = 1; align <= 64; align *= 2) {
        unsigned char *p = (unsigned char *)marv_arena_alloc(&a, 3, align);
        unsigned char *q = (unsigned char *)marv_arena_alloc_top(&a, 5, align);
        ck_assert_ptr_nonnull(p);
        ck_assert_ptr_nonnull(q);
        ck_assert_uint_eq((uintptr_t)p % align, 0);
        ck_assert_uint_eq((uintptr_t)q % align, 0);
        ck_assert(p >= buf + 1 && p + 3 <= q && q + 5 <= buf + sizeof(buf));
    }
    /* alignment 0 is 1; others than powers of two are refused without a change */
    ck_assert_ptr_nonnull(marv_arena_alloc(&a, 1, 0));
    {
        size_t used = a.used, top = a.top;
        ck_assert_ptr_null(marv_arena_alloc(&a, 1, 3));
        ck_assert_ptr_null(marv_arena_alloc_top(&a, 1, 12));
        ck_assert_uint_eq(a.used, used);
        ck_assert_uint_eq(a.top, top);
    }
    ck_assert_uint_ge(MARV_ARENA_ALIGN_MAX, sizeof(double));
    ck_assert_uint_eq(MARV_ARENA_ALIGN_MAX & (MARV_ARENA_ALIGN_MAX - 1), 0);
}
END_TEST

START_TEST(test_arena_exhaustion)
{
    static unsigned char buf[100];
    marv_arena a;
    unsigned char *p, *q;
    size_t mark, top;
    marv_arena_init(&a, buf, sizeof(buf));
    ck_assert_uint_eq(marv_arena_room(&a), 100);
    p = (unsigned char *)marv_arena_alloc(&a, 60, 1);
    ck_assert_ptr_eq(p, buf);
    q = (unsigned char *)marv_arena_alloc_top(&a, 30, 1);
    ck_assert_ptr_eq(q, buf + 70);
    ck_assert_uint_eq(marv_arena_room(&a), 10);
    /* too big from either end: NULL, nothing changes */
    ck_assert_ptr_null(marv_arena_alloc(&a, 11, 1));
    ck_assert_ptr_null(marv_arena_alloc_top(&a, 11, 1));
    ck_assert_ptr_null(marv_arena_alloc(&a, (size_t)-1, 1)); /* no wrap-around */
    ck_assert_ptr_null(marv_arena_alloc_top(&a, (size_t)-1, 1));
    ck_assert_uint_eq(a.used, 60);
    ck_assert_uint_eq(a.top, 30);
    /* exactly what is left fits, then nothing does (not even 0 bytes aligned past the end) */
    ck_assert_ptr_nonnull(marv_arena_alloc(&a, 10, 1));
    ck_assert_uint_eq(marv_arena_room(&a), 0);
    ck_assert_ptr_null(marv_arena_alloc(&a, 1, 1));
    ck_assert_ptr_null(marv_arena_alloc_top(&a, 1, 1));
    /* the last block grows and shrinks in place; an older block cannot */
    marv_arena_reset(&a);
    p = (unsigned char *)marv_arena_alloc(&a, 10, 1);
    q = (unsigned char *)marv_arena_alloc(&a, 10, 1);
    ck_assert_int_eq(marv_arena_resize_last(&a, p, 10, 20), -1);
    ck_assert_int_eq(marv_arena_resize_last(&a, q, 10, 80), 0);
    ck_assert_uint_eq(a.used, 90);
    ck_assert_int_eq(marv_arena_resize_last(&a, q, 80, 91), -1); /* no room */
    ck_assert_int_eq(marv_arena_resize_last(&a, q, 80, 1), 0);
    ck_assert_uint_eq(a.used, 11);
    /* marks: everything after one is given back */
    mark = marv_arena_mark(&a);
    top = marv_arena_top_mark(&a);
    ck_assert_ptr_nonnull(marv_arena_alloc(&a, 40, 1));
    ck_assert_ptr_nonnull(marv_arena_alloc_top(&a, 40, 1));
    ck_assert_ptr_null(marv_arena_alloc(&a, 10, 1));
    marv_arena_release_top(&a, top);
    marv_arena_release(&a, mark);
    ck_assert_uint_eq(a.used, 11);
    ck_assert_uint_eq(a.top, 0);
    marv_arena_release(&a, 50); /* a mark above the current one is ignored */
    ck_assert_uint_eq(a.used, 11);
    /* an arena of nothing */
    marv_arena_init(&a, NULL, 123);
    ck_assert_uint_eq(a.cap, 0);
    ck_assert_ptr_null(marv_arena_alloc(&a, 0, 1));
    ck_assert_ptr_null(marv_arena_alloc(NULL, 1, 1));
    ck_assert_uint_eq(marv_arena_room(NULL), 0);
}
END_TEST

START_TEST(test_arena_high_water)
{
    static unsigned char buf[1000];
    marv_arena a;
    void *p;
    marv_arena_init(&a, buf, sizeof(buf));
    ck_assert_uint_eq(a.high_water, 0);
    p = marv_arena_alloc(&a, 100, 1);
    ck_assert_ptr_nonnull(marv_arena_alloc_top(&a, 50, 1));
    ck_assert_uint_eq(a.high_water, 150);
    ck_assert_int_eq(marv_arena_resize_last(&a, p, 100, 300), 0);
    ck_assert_uint_eq(a.high_water, 350);
    marv_arena_reset(&a); /* giving back keeps the mark */
    ck_assert_uint_eq(a.high_water, 350);
    ck_assert_ptr_nonnull(marv_arena_alloc(&a, 200, 1));
    ck_assert_uint_eq(a.high_water, 350);
    ck_assert_ptr_nonnull(marv_arena_alloc_top(&a, 200, 1));
    ck_assert_uint_eq(a.high_water, 400);
    /* a failed allocation does not count */
    ck_assert_ptr_null(marv_arena_alloc(&a, 601, 1));
    ck_assert_uint_eq(a.high_water, 400);
}
END_TEST

/* ------------------------------------------------------------------------------------------ */
/* The parser in an arena too small                                                           */

/* Deep equality of two trees (types, positions, values, keys, order). */
static int same_tree(const marv_json_value *a, const marv_json_value *b)
{
    size_t i;
    if (a->type != b->type || a->line != b->line || a->col != b->col) {
        return 0;
    }
    switch (a->type) {
    case MARV_JSON_NULL: return 1;
    case MARV_JSON_BOOL: return a->u.boolean == b->u.boolean;
    case MARV_JSON_NUMBER: return memcmp(&a->u.number, &b->u.number, sizeof(double)) == 0;
    case MARV_JSON_STRING:
        return a->u.string.len == b->u.string.len &&
               memcmp(a->u.string.s, b->u.string.s, a->u.string.len + 1) == 0;
    case MARV_JSON_ARRAY:
        if (a->u.array.count != b->u.array.count) {
            return 0;
        }
        for (i = 0; i < a->u.array.count; ++i) {
            if (!same_tree(a->u.array.items[i], b->u.array.items[i])) {
                return 0;
            }
        }
        return 1;
    case MARV_JSON_OBJECT:
        if (a->u.object.count != b->u.object.count) {
            return 0;
        }
        for (i = 0; i < a->u.object.count; ++i) {
            const marv_json_member *x = &a->u.object.members[i], *y = &b->u.object.members[i];
            if (x->key_len != y->key_len || memcmp(x->key, y->key, x->key_len + 1) != 0 ||
                x->line != y->line || x->col != y->col || !same_tree(x->value, y->value)) {
                return 0;
            }
        }
        return 1;
    default: return 0;
    }
}

/* Every kind of block: nested objects and arrays, escapes, raw UTF-8, a number longer than
 * the parser's small buffer (its copy goes on the top stack), empty containers. */
static const char SMALL_DOC[] =
    "{\"name\": \"gr\\u00fc\xC3\x9F \\ud83d\\ude00\\n\", \"cases\": [\n"
    " {\"a\": [1, -2.5e3, true, false, null, [], {}], \"b\": {\"c\": {\"d\": [[\"x\"]]}}},\n"
    " {\"long\": 1234567890123456789012345678901234567890123456789012345678901234567890.5},\n"
    " \"\", [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16]], \"z\": {}}";

START_TEST(test_parse_in_every_arena_size)
{
    /* every buffer from malloc: the same alignment of the base (8 is the most the parser
     * asks), so the same padding and the same need whatever the size */
    unsigned char *big = (unsigned char *)malloc(1u << 16);
    marv_arena ref_arena;
    marv_json_error e;
    const marv_json_value *ref;
    size_t len = strlen(SMALL_DOC), need, cap, n_ok = 0;
    ck_assert_ptr_nonnull(big);
    ck_assert_uint_eq((uintptr_t)big % 8u, 0);
    marv_arena_init(&ref_arena, big, 1u << 16);
    ref = marv_json_parse(SMALL_DOC, len, &ref_arena, &e);
    ck_assert_msg(ref != NULL, "%d:%d %s", e.line, e.col, e.message);
    ck_assert_uint_eq(ref_arena.top, 0); /* the scratch stack is empty again */
    need = ref_arena.high_water;
    ck_assert_uint_gt(need, ref_arena.used); /* the scratch counted in the peak */
    /* The top stack's blocks are aligned down from the buffer's end, so their padding (a few
     * bytes) depends on the size: around `need` a size may just pass or just fail. Whatever
     * the size: a tree identical to the reference, or a clean out-of-memory error. */
    for (cap = 0; cap <= need + 64; ++cap) {
        /* exactly cap bytes of heap (here, in a test): AddressSanitizer sees any overrun */
        unsigned char *mem = (unsigned char *)malloc(cap > 0 ? cap : 1);
        marv_arena a;
        const marv_json_value *v;
        ck_assert_ptr_nonnull(mem);
        ck_assert_uint_eq((uintptr_t)mem % 8u, 0);
        marv_arena_init(&a, mem, cap);
        v = marv_json_parse(SMALL_DOC, len, &a, &e);
        if (v == NULL) {
            char want[128];
            ck_assert_msg(cap < need + MARV_ARENA_ALIGN_MAX, "cap %lu (need %lu): %s",
                          (unsigned long)cap, (unsigned long)need, e.message);
            ck_assert_int_eq(e.out_of_memory, 1);
            ck_assert_int_eq(e.line, 0);
            ck_assert_int_eq(e.col, 0);
            snprintf(want, sizeof(want), "too large: needs more than %lu bytes of parser memory",
                     (unsigned long)cap);
            ck_assert_str_eq(e.message, want);
            ck_assert_uint_eq(a.used, 0); /* everything given back */
            ck_assert_uint_eq(a.top, 0);
        } else {
            ck_assert_msg(cap + MARV_ARENA_ALIGN_MAX > need, "cap %lu accepted (need %lu)",
                          (unsigned long)cap, (unsigned long)need);
            ck_assert_int_eq(e.out_of_memory, 0);
            ck_assert(same_tree(v, ref));
            ck_assert_uint_eq(a.used, ref_arena.used);
            ck_assert_uint_eq(a.top, 0);
            ++n_ok;
        }
        ck_assert_uint_le(a.high_water, cap);
        free(mem);
    }
    ck_assert_uint_ge(n_ok, 64);
    /* a syntax error with enough memory is a syntax error, and gives everything back too */
    {
        const char *bad = "{\"a\": [1, 2, {\"b\": \"c\"}, x]}";
        marv_arena a;
        marv_arena_init(&a, big, 1u << 16);
        ck_assert_ptr_nonnull(marv_arena_alloc(&a, 10, 1));
        ck_assert_ptr_null(marv_json_parse(bad, strlen(bad), &a, &e));
        ck_assert_int_eq(e.out_of_memory, 0);
        ck_assert_int_eq(e.col, 26);
        ck_assert_uint_eq(a.used, 10);
        ck_assert_uint_eq(a.top, 0);
    }
    /* no arena: out of memory, not a crash */
    ck_assert_ptr_null(marv_json_parse("[1]", 3, NULL, &e));
    ck_assert_int_eq(e.out_of_memory, 1);
    ck_assert_str_eq(e.message, "too large: needs more than 0 bytes of parser memory");
    free(big);
}
END_TEST

/* 1000 elements in one array and 1000 keys in one object: linear (no regrowth copies), the
 * tree's size as documented in json.h (a value, a pointer per item, its slot while open). */
START_TEST(test_parse_large_containers)
{
    static char text[64 * 1024];
    static unsigned char mem[1u << 20];
    marv_arena a;
    marv_json_error e;
    const marv_json_value *v;
    size_t n = 0, i;
    n += (size_t)snprintf(text + n, sizeof(text) - n, "[");
    for (i = 0; i < 1000; ++i) {
        n += (size_t)snprintf(text + n, sizeof(text) - n, "%s%lu", i > 0 ? "," : "",
                              (unsigned long)i);
    }
    n += (size_t)snprintf(text + n, sizeof(text) - n, "]");
    marv_arena_init(&a, mem, sizeof(mem));
    v = marv_json_parse(text, n, &a, &e);
    ck_assert_ptr_nonnull(v);
    ck_assert_uint_eq(v->u.array.count, 1000);
    ck_assert_double_eq(v->u.array.items[999]->u.number, 999.0);
    ck_assert_uint_eq(a.used, 1001 * sizeof(marv_json_value) + 1000 * sizeof(marv_json_value *));
    ck_assert_uint_eq(a.high_water, a.used + 1000 * sizeof(marv_json_value *));
    /* json.h's bound: the densest document, one value per 2 bytes, needs 24 bytes a byte */
    n = 0;
    n += (size_t)snprintf(text + n, sizeof(text) - n, "[0");
    for (i = 1; i < 1000; ++i) {
        n += (size_t)snprintf(text + n, sizeof(text) - n, ",0");
    }
    n += (size_t)snprintf(text + n, sizeof(text) - n, "]");
    marv_arena_init(&a, mem, sizeof(mem));
    v = marv_json_parse(text, n, &a, &e);
    ck_assert_ptr_nonnull(v);
    ck_assert_uint_le(a.high_water, 24u * n + 64u);
    n = 0;
    n += (size_t)snprintf(text + n, sizeof(text) - n, "{");
    for (i = 0; i < 1000; ++i) {
        n += (size_t)snprintf(text + n, sizeof(text) - n, "%s\"k%lu\":%lu", i > 0 ? "," : "",
                              (unsigned long)i, (unsigned long)i);
    }
    n += (size_t)snprintf(text + n, sizeof(text) - n, "}");
    marv_arena_init(&a, mem, sizeof(mem));
    v = marv_json_parse(text, n, &a, &e);
    ck_assert_ptr_nonnull(v);
    ck_assert_uint_eq(v->u.object.count, 1000);
    ck_assert_str_eq(v->u.object.members[999].key, "k999");
    ck_assert_double_eq(marv_json_get(v, "k500")->u.number, 500.0);
    /* per member: itself, its slot while the object is open, its value and its key (5 bytes
     * padded to the value's alignment), and the object */
    ck_assert_uint_le(a.high_water, 1000u * (2u * sizeof(marv_json_member) +
                                             sizeof(marv_json_value) + 8u) +
                                        sizeof(marv_json_value));
}
END_TEST

static Suite *suite(void)
{
    Suite *s = suite_create("sim_json");
    TCase *ok = tcase_create("accept");
    TCase *bad = tcase_create("reject");
    TCase *mem = tcase_create("memory");
    tcase_add_test(ok, test_accept_scalars);
    tcase_add_test(ok, test_accept_numbers);
    tcase_add_test(ok, test_accept_strings_and_escapes);
    tcase_add_test(ok, test_accept_structures);
    tcase_add_test(ok, test_accept_deep_nesting_limit);
    tcase_add_test(ok, test_not_nul_terminated);
    tcase_add_test(bad, test_reject_grammar);
    tcase_add_test(bad, test_reject_numbers);
    tcase_add_test(bad, test_reject_strings);
    tcase_add_test(bad, test_reject_duplicate_keys);
    tcase_add_test(bad, test_positions_multiline);
    tcase_add_test(mem, test_arena_alignment);
    tcase_add_test(mem, test_arena_exhaustion);
    tcase_add_test(mem, test_arena_high_water);
    tcase_add_test(mem, test_parse_in_every_arena_size);
    tcase_add_test(mem, test_parse_large_containers);
    tcase_set_timeout(mem, 60);
    suite_add_tcase(s, ok);
    suite_add_tcase(s, bad);
    suite_add_tcase(s, mem);
    return s;
}

int main(void)
{
    SRunner *sr = srunner_create(suite());
    int failed;
    srunner_run_all(sr, CK_NORMAL);
    failed = srunner_ntests_failed(sr);
    srunner_free(sr);
    return failed == 0 ? EXIT_SUCCESS : EXIT_FAILURE;
}
