/* Key-path errors, typed getters, documents, files and the canonical writer; no heap (the
 * caller's arena and buffers). See io.h. */
#include "marv_mission/io.h"

#include <errno.h>
#include <locale.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h> /* strtod */
#include <string.h>

/* ------------------------------------------------------------------------------------------ */
/* Error context with a key path                                                              */

void marv_mission_rd_init(marv_mission_reader *r, const char *source, const char *prefix,
                          char *err, size_t errlen)
{
    memset(r, 0, sizeof(*r));
    r->err = err;
    r->errlen = errlen;
    r->source = source;
    if (prefix != NULL && prefix[0] != '\0') {
        (void)snprintf(r->path, sizeof(r->path), "%s", prefix);
        r->plen = strlen(r->path);
    }
    if (err != NULL && errlen > 0) {
        err[0] = '\0';
    }
}

static void verror(marv_mission_reader *r, const char *fmt, va_list ap)
{
    char msg[320];
    if (r->failed) {
        return;
    }
    r->failed = 1;
    /* ap is started just above (or by the caller, which passes it on started);
     * clang-analyzer 14 loses the va_start across the call (a false positive) */
    /* NOLINTNEXTLINE(clang-analyzer-valist.Uninitialized) */
    (void)vsnprintf(msg, sizeof(msg), fmt, ap);
    if (r->err != NULL && r->errlen > 0) {
        (void)snprintf(r->err, r->errlen, "scenario error: %s%s%s: %s",
                 r->source != NULL ? r->source : "", r->source != NULL ? ": " : "",
                 r->plen > 0 ? r->path : "(top level)", msg);
    }
}

void marv_mission_rd_error(marv_mission_reader *r, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    verror(r, fmt, ap);
    va_end(ap);
}

/* Append text to the path, with non-printable bytes shown as '?'. */
static void path_append(marv_mission_reader *r, const char *s, size_t n)
{
    size_t i;
    for (i = 0; i < n && r->plen + 1 < sizeof(r->path); ++i) {
        unsigned char ch = (unsigned char)s[i];
        r->path[r->plen++] = (char)((ch >= 0x20u && ch < 0x7Fu) ? ch : (unsigned char)'?');
    }
    r->path[r->plen] = '\0';
}

void marv_mission_rd_append(marv_mission_reader *r, const char *text)
{
    path_append(r, text, strlen(text));
}

size_t marv_mission_rd_push_keyn(marv_mission_reader *r, const char *key, size_t n)
{
    size_t saved = r->plen;
    if (n > 60) {
        n = 60;
    }
    if (r->plen > 0) {
        path_append(r, ".", 1);
    }
    path_append(r, key, n);
    return saved;
}

size_t marv_mission_rd_push_key(marv_mission_reader *r, const char *key)
{
    return marv_mission_rd_push_keyn(r, key, strlen(key));
}

size_t marv_mission_rd_push_index(marv_mission_reader *r, size_t i)
{
    char b[32];
    size_t saved = r->plen;
    (void)snprintf(b, sizeof(b), "[%lu]", (unsigned long)i);
    path_append(r, b, strlen(b));
    return saved;
}

void marv_mission_rd_pop(marv_mission_reader *r, size_t mark)
{
    r->plen = mark;
    r->path[mark] = '\0';
}

int marv_mission_rd_fail(marv_mission_reader *r, const char *key, const char *fmt, ...)
{
    va_list ap;
    size_t s = marv_mission_rd_push_key(r, key);
    va_start(ap, fmt);
    verror(r, fmt, ap);
    va_end(ap);
    marv_mission_rd_pop(r, s);
    return -1;
}

/* ------------------------------------------------------------------------------------------ */
/* Typed getters                                                                              */

static const char *tname(const marv_json_value *v) { return marv_json_type_name(v->type); }

int marv_mission_rd_need_object(marv_mission_reader *r, const marv_json_value *v)
{
    if (v->type != MARV_JSON_OBJECT) {
        marv_mission_rd_error(r, "must be an object (got %s)", tname(v));
        return -1;
    }
    return 0;
}

int marv_mission_rd_check_keys(marv_mission_reader *r, const marv_json_value *obj,
                               const char *const *allowed, size_t n_allowed)
{
    size_t i, j;
    for (i = 0; i < obj->u.object.count; ++i) {
        const marv_json_member *m = &obj->u.object.members[i];
        int ok = 0;
        for (j = 0; j < n_allowed; ++j) {
            if (strlen(allowed[j]) == m->key_len && memcmp(allowed[j], m->key, m->key_len) == 0) {
                ok = 1;
                break;
            }
        }
        if (!ok) {
            char list[320];
            size_t len = 0;
            list[0] = '\0';
            for (j = 0; j < n_allowed && len < sizeof(list); ++j) {
                int w = snprintf(list + len, sizeof(list) - len, "%s%s", j > 0 ? ", " : "",
                                 allowed[j]);
                if (w < 0) {
                    break;
                }
                len += (size_t)w;
            }
            marv_mission_rd_push_keyn(r, m->key, m->key_len);
            marv_mission_rd_error(r, "unknown key (expected one of: %s)", list);
            return -1;
        }
    }
    return 0;
}

int marv_mission_rd_member(marv_mission_reader *r, const marv_json_value *obj, const char *key,
                           int required, const marv_json_value **out)
{
    const marv_json_value *v = marv_json_get(obj, key);
    if (v == NULL) {
        if (required) {
            size_t s = marv_mission_rd_push_key(r, key);
            marv_mission_rd_error(r, "missing required key");
            marv_mission_rd_pop(r, s);
            return -1;
        }
        return 0;
    }
    *out = v;
    return 1;
}

int marv_mission_rd_number(marv_mission_reader *r, const marv_json_value *obj, const char *key,
                           int required, double *out)
{
    const marv_json_value *v = NULL;
    int rc = marv_mission_rd_member(r, obj, key, required, &v);
    if (rc <= 0) {
        return rc;
    }
    if (v->type != MARV_JSON_NUMBER) {
        return marv_mission_rd_fail(r, key, "must be a number (got %s)", tname(v));
    }
    *out = v->u.number;
    return 1;
}

int marv_mission_rd_number_or_null(marv_mission_reader *r, const marv_json_value *obj,
                                   const char *key, double *out, int *enabled)
{
    const marv_json_value *v = NULL;
    int rc = marv_mission_rd_member(r, obj, key, 0, &v);
    if (rc <= 0) {
        return rc;
    }
    if (v->type == MARV_JSON_NULL) {
        *enabled = 0;
        return 1;
    }
    if (v->type != MARV_JSON_NUMBER) {
        return marv_mission_rd_fail(r, key, "must be a number or null (got %s)", tname(v));
    }
    *enabled = 1;
    *out = v->u.number;
    return 1;
}

int marv_mission_rd_integer(marv_mission_reader *r, const marv_json_value *obj, const char *key,
                            double lo, double hi, double *out)
{
    const marv_json_value *v = NULL;
    double d;
    int rc = marv_mission_rd_member(r, obj, key, 0, &v);
    if (rc <= 0) {
        return rc;
    }
    if (v->type != MARV_JSON_NUMBER) {
        return marv_mission_rd_fail(r, key, "must be an integer (got %s)", tname(v));
    }
    d = v->u.number;
    if (floor(d) != d || d < lo || d > hi) {
        return marv_mission_rd_fail(r, key, "must be an integer in %.17g..%.17g (got %.17g)", lo,
                                    hi, d);
    }
    *out = d;
    return 1;
}

void marv_mission_quoted_list(char *buf, size_t n, const char *const *names, size_t count)
{
    size_t i, len = 0;
    if (n == 0) {
        return;
    }
    buf[0] = '\0';
    for (i = 0; i < count && len < n; ++i) {
        int w = snprintf(buf + len, n - len, "%s\"%s\"", i > 0 ? ", " : "", names[i]);
        if (w < 0) {
            return;
        }
        len += (size_t)w;
    }
}

int marv_mission_rd_string(marv_mission_reader *r, const marv_json_value *obj, const char *key,
                           int required, const marv_json_value **out)
{
    const marv_json_value *v = NULL;
    int rc = marv_mission_rd_member(r, obj, key, required, &v);
    if (rc <= 0) {
        return rc;
    }
    if (v->type != MARV_JSON_STRING) {
        return marv_mission_rd_fail(r, key, "must be a string (got %s)", tname(v));
    }
    *out = v;
    return 1;
}

int marv_mission_rd_enum(marv_mission_reader *r, const marv_json_value *obj, const char *key,
                         const char *const *names, size_t count, int *out)
{
    const marv_json_value *v = NULL;
    size_t i;
    char list[160];
    int rc = marv_mission_rd_string(r, obj, key, 0, &v);
    if (rc <= 0 || v == NULL) {
        return rc <= 0 ? rc : marv_mission_rd_fail(r, key, "must be a string");
    }
    for (i = 0; i < count; ++i) {
        if (strlen(names[i]) == v->u.string.len && strcmp(names[i], v->u.string.s) == 0) {
            *out = (int)i;
            return 1;
        }
    }
    marv_mission_quoted_list(list, sizeof(list), names, count);
    return marv_mission_rd_fail(r, key, "must be one of %s (got \"%.40s\")", list, v->u.string.s);
}

int marv_mission_rd_number_array(marv_mission_reader *r, const marv_json_value *obj,
                                 const char *key, size_t want, const char *want_text,
                                 double *out)
{
    const marv_json_value *v = NULL;
    size_t i, s;
    int rc = marv_mission_rd_member(r, obj, key, 0, &v);
    if (rc <= 0) {
        return rc;
    }
    s = marv_mission_rd_push_key(r, key);
    if (v->type != MARV_JSON_ARRAY) {
        marv_mission_rd_error(r, "must be an array of numbers (got %s)", tname(v));
        return -1;
    }
    if (v->u.array.count != want) {
        marv_mission_rd_error(r, "must have %s = %lu entries (got %lu)", want_text,
                              (unsigned long)want, (unsigned long)v->u.array.count);
        return -1;
    }
    for (i = 0; i < want; ++i) {
        const marv_json_value *e = v->u.array.items[i];
        if (e->type != MARV_JSON_NUMBER) {
            marv_mission_rd_push_index(r, i);
            marv_mission_rd_error(r, "must be a number (got %s)", tname(e));
            return -1;
        }
        out[i] = e->u.number;
    }
    marv_mission_rd_pop(r, s);
    return 1;
}

/* ------------------------------------------------------------------------------------------ */
/* Documents                                                                                  */

/* "scenario error: [<source>: ]too large: needs more than N bytes of parser memory" */
static void too_large(char *err, size_t errlen, const char *source, const marv_arena *arena)
{
    if (err != NULL && errlen > 0) {
        (void)snprintf(err, errlen, "scenario error: %s%stoo large: needs more than %lu bytes of "
                              "parser memory",
                 source != NULL ? source : "", source != NULL ? ": " : "",
                 (unsigned long)(arena != NULL ? arena->cap : 0u));
    }
}

int marv_mission_parse_document(const char *text, size_t len, const char *source,
                                marv_arena *arena, size_t case_size, marv_mission_case_fn parse,
                                marv_mission_name_fn name_of, void **cases_out,
                                size_t *count_out, char *err, size_t errlen)
{
    marv_json_error jerr;
    marv_json_value *root;
    const marv_json_value *cases;
    marv_mission_reader c;
    unsigned char *out = NULL;
    size_t count = 0, i, mark;
    int rc = 0;

    marv_mission_rd_init(&c, source, NULL, err, errlen);
    if (cases_out == NULL || count_out == NULL || parse == NULL || name_of == NULL ||
        case_size == 0) {
        marv_mission_rd_error(&c, "internal: NULL argument");
        return MARV_MISSION_E_INVALID;
    }
    *cases_out = NULL;
    *count_out = 0;
    mark = marv_arena_mark(arena);
    root = marv_json_parse(text, len, arena, &jerr);
    if (root == NULL) {
        if (jerr.out_of_memory) {
            too_large(err, errlen, source, arena);
            return MARV_MISSION_E_NOMEM;
        }
        if (err != NULL && errlen > 0) {
            (void)snprintf(err, errlen, "scenario error: %s%s%d:%d: %s", source != NULL ? source : "",
                     source != NULL ? ":" : "", jerr.line, jerr.col, jerr.message);
        }
        return MARV_MISSION_E_SYNTAX;
    }
    if (root->type != MARV_JSON_OBJECT) {
        marv_mission_rd_error(&c, "must be an object (a scenario or {\"cases\": [...]}), got %s",
                              tname(root));
        marv_arena_release(arena, mark);
        return MARV_MISSION_E_INVALID;
    }
    cases = marv_json_get(root, "cases");
    if (cases == NULL) {
        count = 1;
    } else {
        if (root->u.object.count != 1) {
            for (i = 0; i < root->u.object.count; ++i) {
                const marv_json_member *m = &root->u.object.members[i];
                if (!(m->key_len == 5 && memcmp(m->key, "cases", 5) == 0)) {
                    marv_mission_rd_push_keyn(&c, m->key, m->key_len);
                    marv_mission_rd_error(&c, "not allowed next to \"cases\" (a file holds one "
                                              "scenario or {\"cases\": [...]})");
                    break;
                }
            }
            marv_arena_release(arena, mark);
            return MARV_MISSION_E_INVALID;
        }
        if (cases->type != MARV_JSON_ARRAY || cases->u.array.count == 0) {
            marv_mission_rd_push_key(&c, "cases");
            marv_mission_rd_error(&c, "must be a non-empty array of scenarios (got %s%s)",
                                  tname(cases), cases->type == MARV_JSON_ARRAY ? ", empty" : "");
            marv_arena_release(arena, mark);
            return MARV_MISSION_E_INVALID;
        }
        count = cases->u.array.count;
    }
    /* count * case_size cannot overflow when it fits in the arena: check before multiplying */
    if (count > marv_arena_room(arena) / case_size ||
        (out = (unsigned char *)marv_arena_alloc(arena, count * case_size,
                                                 MARV_ARENA_ALIGN_MAX)) == NULL) {
        too_large(err, errlen, source, arena);
        marv_arena_release(arena, mark);
        return MARV_MISSION_E_NOMEM;
    }
    memset(out, 0, count * case_size);
    if (cases == NULL) {
        if (parse(&c, root, out) != 0) {
            rc = MARV_MISSION_E_INVALID;
        }
    } else {
        for (i = 0; i < count && rc == 0; ++i) {
            char pre[48];
            (void)snprintf(pre, sizeof(pre), "cases[%lu]", (unsigned long)i);
            marv_mission_rd_pop(&c, 0);
            marv_mission_rd_append(&c, pre);
            if (parse(&c, cases->u.array.items[i], out + i * case_size) != 0) {
                rc = MARV_MISSION_E_INVALID;
                break;
            }
            for (size_t j = 0; j < i; ++j) {
                const char *a = name_of(out + j * case_size);
                const char *b = name_of(out + i * case_size);
                if (strcmp(a, b) == 0) {
                    marv_mission_rd_push_key(&c, "name");
                    marv_mission_rd_error(&c, "duplicate of cases[%lu].name (\"%s\")",
                                          (unsigned long)j, b);
                    rc = MARV_MISSION_E_INVALID;
                    break;
                }
            }
        }
    }
    if (rc != 0) {
        marv_arena_release(arena, mark);
        return rc;
    }
    *cases_out = out;
    *count_out = count;
    return 0;
}

int marv_mission_read_file(const char *filename, marv_arena *arena, char **text,
                           size_t *len_out, char *err, size_t errlen)
{
    FILE *f;
    char *room, *buf;
    size_t len, most = 0;
    int over;
    if (text != NULL) {
        *text = NULL;
    }
    if (len_out != NULL) {
        *len_out = 0;
    }
    if (filename == NULL || text == NULL || len_out == NULL) {
        if (err != NULL && errlen > 0) {
            (void)snprintf(err, errlen, "scenario error: no file name");
        }
        return MARV_MISSION_E_IO;
    }
    f = fopen(filename, "rb");
    if (f == NULL) {
        if (err != NULL && errlen > 0) {
            (void)snprintf(err, errlen, "scenario error: %s: cannot open: %s", filename,
                     strerror(errno));
        }
        return MARV_MISSION_E_IO;
    }
    /* into the free room (the largest file that fits: the room less the NUL), then taken as
     * one block of exactly the file and its NUL */
    room = (char *)marv_arena_free_space(arena, &most);
    most = most > 0u ? most - 1u : 0u;
    len = room != NULL ? fread(room, 1, most, f) : 0u;
    /* full: one more byte means the file is bigger */
    over = room == NULL || (len == most && !ferror(f) && fgetc(f) != EOF);
    if (ferror(f)) {
        if (err != NULL && errlen > 0) {
            (void)snprintf(err, errlen, "scenario error: %s: read error", filename);
        }
        (void)fclose(f);
        return MARV_MISSION_E_IO;
    }
    (void)fclose(f);
    if (over) {
        if (err != NULL && errlen > 0) {
            (void)snprintf(err, errlen, "scenario error: %s: file too large (> %lu bytes)", filename,
                     (unsigned long)most);
        }
        return MARV_MISSION_E_NOMEM;
    }
    buf = (char *)marv_arena_alloc(arena, len + 1u, 1u); /* == room: it fits */
    if (buf == NULL) {
        return MARV_MISSION_E_NOMEM; /* cannot happen: len + 1 <= the room */
    }
    buf[len] = '\0';
    *text = buf;
    *len_out = len;
    return 0;
}

/* ------------------------------------------------------------------------------------------ */
/* Canonical JSON writer                                                                      */

void marv_mission_wr_init(marv_mission_writer *w, char *buf, size_t cap)
{
    w->buf = buf;
    w->len = 0;
    w->cap = buf != NULL ? cap : 0u;
    w->overflow = w->cap == 0u;
    if (w->cap > 0u) {
        buf[0] = '\0';
    }
}

void marv_mission_wr_put(marv_mission_writer *w, const char *fmt, ...)
{
    va_list ap;
    int n;
    size_t room;
    if (w->overflow) {
        return;
    }
    room = w->cap - w->len; /* >= 1: the NUL always fits */
    va_start(ap, fmt);
    /* ap is started just above (or by the caller, which passes it on started);
     * clang-analyzer 14 loses the va_start across the call (a false positive) */
    /* NOLINTNEXTLINE(clang-analyzer-valist.Uninitialized) */
    n = vsnprintf(w->buf + w->len, room, fmt, ap);
    va_end(ap);
    if (n < 0 || (size_t)n >= room) {
        w->overflow = 1;
        w->buf[w->len] = '\0'; /* keep the text whole up to the last complete put */
        return;
    }
    w->len += (size_t)n;
}

void marv_mission_wr_num(marv_mission_writer *w, double v)
{
    char b[40];
    int prec;
    const struct lconv *lc = localeconv();
    char point = '.';
    char *q;
    if (lc != NULL && lc->decimal_point != NULL && lc->decimal_point[0] != '\0') {
        point = lc->decimal_point[0];
    }
    for (prec = 15; prec <= 17; ++prec) {
        (void)snprintf(b, sizeof(b), "%.*g", prec, v);
        if (strtod(b, NULL) == v) {
            break;
        }
    }
    q = strchr(b, point); /* JSON always uses '.', whatever the C locale says */
    if (q != NULL) {
        *q = '.';
    }
    marv_mission_wr_put(w, "%s", b);
}

void marv_mission_wr_key_num(marv_mission_writer *w, const char *key, double v, int comma)
{
    marv_mission_wr_put(w, "%s\"%s\":", comma ? "," : "", key);
    marv_mission_wr_num(w, v);
}

void marv_mission_wr_num_array(marv_mission_writer *w, const double *v, int n)
{
    int i;
    marv_mission_wr_put(w, "[");
    for (i = 0; i < n; ++i) {
        if (i > 0) {
            marv_mission_wr_put(w, ",");
        }
        marv_mission_wr_num(w, v[i]);
    }
    marv_mission_wr_put(w, "]");
}

void marv_mission_wr_str(marv_mission_writer *w, const char *s)
{
    marv_mission_wr_put(w, "\"");
    for (; *s != '\0'; ++s) {
        unsigned char ch = (unsigned char)*s;
        if (ch == '"' || ch == '\\') {
            marv_mission_wr_put(w, "\\%c", (char)ch);
        } else if (ch < 0x20u) {
            marv_mission_wr_put(w, "\\u%04x", (unsigned)ch);
        } else {
            marv_mission_wr_put(w, "%c", (char)ch);
        }
    }
    marv_mission_wr_put(w, "\"");
}
