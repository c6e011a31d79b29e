/* Strict RFC 8259 parser: accepted documents decode to the expected values; rejected ones
 * report the right line:column. */
#include <check.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "marv_mission/json.h"

static marv_json_value *parse(const char *s, marv_json_error *e)
{
    return marv_json_parse(s, strlen(s), e);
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
    marv_json_free(v);
    v = parse(" \t\r\n false \n", &e);
    ck_assert_int_eq(v->u.boolean, 0);
    marv_json_free(v);
    v = parse("null", &e);
    ck_assert_int_eq(v->type, MARV_JSON_NULL);
    marv_json_free(v);
    v = parse("-0", &e);
    ck_assert_int_eq(v->type, MARV_JSON_NUMBER);
    ck_assert_double_eq(v->u.number, 0.0);
    marv_json_free(v);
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
        marv_json_free(v);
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
    marv_json_free(v);
    v = parse("\"\\u00e9\\u20AC\"", &e); /* e-acute, euro sign */
    ck_assert_str_eq(v->u.string.s, "\xC3\xA9\xE2\x82\xAC");
    marv_json_free(v);
    v = parse("\"\\ud83d\\ude00\"", &e); /* U+1F600 via surrogate pair */
    ck_assert_str_eq(v->u.string.s, "\xF0\x9F\x98\x80");
    marv_json_free(v);
    v = parse("\"a\\u0000b\"", &e);
    ck_assert_uint_eq(v->u.string.len, 3);
    ck_assert_int_eq(memcmp(v->u.string.s, "a\0b", 3), 0);
    marv_json_free(v);
    v = parse("\"gr\xC3\xBC\xC3\x9F \xE2\x82\xAC \xF0\x9F\x98\x80\"", &e); /* raw UTF-8 */
    ck_assert_ptr_nonnull(v);
    ck_assert_uint_eq(v->u.string.len, 15);
    marv_json_free(v);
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
    marv_json_free(v);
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
    marv_json_free(v);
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
        marv_json_free(v);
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
    marv_json_value *v = marv_json_parse(buf, 3, &e);
    ck_assert_ptr_nonnull(v);
    ck_assert_uint_eq(v->u.array.count, 1);
    marv_json_free(v);
    v = marv_json_parse("12345", 2, &e);
    ck_assert_double_eq(v->u.number, 12.0);
    marv_json_free(v);
    ck_assert_ptr_null(marv_json_parse(NULL, 0, &e));
    ck_assert_ptr_null(marv_json_parse("1 2", 3, NULL)); /* err may be NULL */
    marv_json_free(NULL);
}
END_TEST

static Suite *suite(void)
{
    Suite *s = suite_create("sim_json");
    TCase *ok = tcase_create("accept");
    TCase *bad = tcase_create("reject");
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
    suite_add_tcase(s, ok);
    suite_add_tcase(s, bad);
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
