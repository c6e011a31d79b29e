/**
 * @file io.h
 * @brief The building blocks of the mission and scenario file parsers (host code): a key-path
 *        error context with typed getters, the document level (one object or
 *        {"cases": [...]}, file reading) and the canonical JSON writer.
 *
 * The mission parser (mission.h) and the simulator's scenario parser (sim_host scenario.c)
 * both use these, so that every message has the same form:
 *   "scenario error: [<source>: ]<key path>: <problem>"
 * e.g. "scenario error: cases[2].path.a_m: must be > 0"; the key path of the top level is
 * "(top level)"; JSON syntax errors are "scenario error: [<source>:]<line>:<col>: <problem>".
 *
 * Getters return 1 (value read), 0 (key absent, output untouched) or -1 (error reported).
 * Only the first error of a context is kept.
 *
 * No heap: documents and files go into the caller's arena (arena.h), the writer into the
 * caller's buffer.
 */
#ifndef MARV_MISSION_IO_H
#define MARV_MISSION_IO_H

#include <stddef.h>

#include "marv_mission/arena.h"
#include "marv_mission/json.h"

#ifdef __cplusplus
extern "C" {
#endif

/** Return codes of the file functions (mission.h and the scenario parser share them). */
#define MARV_MISSION_E_IO (-1101)      /**< file cannot be opened/read */
#define MARV_MISSION_E_SYNTAX (-1102)  /**< not valid JSON */
#define MARV_MISSION_E_INVALID (-1103) /**< valid JSON, invalid mission/scenario */
#define MARV_MISSION_E_NOMEM (-1104)   /**< the caller's arena is too small */
#define MARV_MISSION_E_NO_CASE (-1105) /**< the case asked for is not in the file */

/** Key-path error context (caller-owned). */
typedef struct {
    char path[512];
    size_t plen;
    char *err;
    size_t errlen;
    const char *source;     /**< file name or NULL, inserted into messages */
    int failed;
} marv_mission_reader;

/** Starts a context; prefix (NULL or "") is the initial key path, e.g. "cases[2]". */
void marv_mission_rd_init(marv_mission_reader *r, const char *source, const char *prefix,
                          char *err, size_t errlen);
/** Reports "<path>: <printf message>" (only the first error is kept). */
void marv_mission_rd_error(marv_mission_reader *r, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
/** Pushes ".key" (n bytes; non-printable bytes shown as '?'); returns the mark for pop. */
size_t marv_mission_rd_push_keyn(marv_mission_reader *r, const char *key, size_t n);
size_t marv_mission_rd_push_key(marv_mission_reader *r, const char *key);
/** Pushes "[i]". */
size_t marv_mission_rd_push_index(marv_mission_reader *r, size_t i);
/** Appends raw text to the path (no dot). */
void marv_mission_rd_append(marv_mission_reader *r, const char *text);
void marv_mission_rd_pop(marv_mission_reader *r, size_t mark);
/** Reports "<path>.<key>: <message>" for a value check; returns -1. */
int marv_mission_rd_fail(marv_mission_reader *r, const char *key, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 3, 4)))
#endif
    ;

/** -1 with "must be an object (got T)" unless v is an object, else 0. */
int marv_mission_rd_need_object(marv_mission_reader *r, const marv_json_value *v);
/**
 * Every member of obj must be one of allowed[] (n_allowed names); else
 * "<key>: unknown key (expected one of: a, b, ...)" and -1.
 */
int marv_mission_rd_check_keys(marv_mission_reader *r, const marv_json_value *obj,
                               const char *const *allowed, size_t n_allowed);
int marv_mission_rd_member(marv_mission_reader *r, const marv_json_value *obj, const char *key,
                           int required, const marv_json_value **out);
int marv_mission_rd_number(marv_mission_reader *r, const marv_json_value *obj, const char *key,
                           int required, double *out);
/** Number or null: null sets *enabled = 0, a number sets it to 1. */
int marv_mission_rd_number_or_null(marv_mission_reader *r, const marv_json_value *obj,
                                   const char *key, double *out, int *enabled);
/** Integer in [lo, hi]. */
int marv_mission_rd_integer(marv_mission_reader *r, const marv_json_value *obj, const char *key,
                            double lo, double hi, double *out);
int marv_mission_rd_string(marv_mission_reader *r, const marv_json_value *obj, const char *key,
                           int required, const marv_json_value **out);
/** A string that must be one of names[0..count-1]; *out = its index. */
int marv_mission_rd_enum(marv_mission_reader *r, const marv_json_value *obj, const char *key,
                         const char *const *names, size_t count, int *out);
/** Array of exactly `want` numbers ("must have <want_text> = <want> entries" otherwise). */
int marv_mission_rd_number_array(marv_mission_reader *r, const marv_json_value *obj,
                                 const char *key, size_t want, const char *want_text,
                                 double *out);
/** "\"a\", \"b\", ..." into buf. */
void marv_mission_quoted_list(char *buf, size_t n, const char *const *names, size_t count);

/**
 * One case of a document: parse v into the case (caller's struct, zeroed) with the reader's
 * path set to the case ("" or "cases[i]"); return 0 or -1 with the error reported.
 */
typedef int (*marv_mission_case_fn)(marv_mission_reader *r, const marv_json_value *v,
                                    void *case_out);
/** The case's name (for the duplicate check). */
typedef const char *(*marv_mission_name_fn)(const void *case_in);

/**
 * Parses a document: one case object or {"cases": [...]} ("cases" the only key, a non-empty
 * array, names unique). The JSON tree and the cases come from arena: on success *cases_out
 * is an array of *count_out zeroed-then-parsed cases of case_size bytes (aligned to
 * MARV_ARENA_ALIGN_MAX) after the tree, both valid while the arena keeps its blocks (release
 * it to the mark taken before the call when done); on failure *cases_out is NULL, *count_out 0
 * and the arena as before the call.
 * @return 0, MARV_MISSION_E_SYNTAX, MARV_MISSION_E_INVALID or MARV_MISSION_E_NOMEM (the arena
 *         is too small: "scenario error: [<source>: ]too large: needs more than N bytes of
 *         parser memory", N = the arena's cap).
 */
int marv_mission_parse_document(const char *text, size_t len, const char *source,
                                marv_arena *arena, size_t case_size, marv_mission_case_fn parse,
                                marv_mission_name_fn name_of, void **cases_out,
                                size_t *count_out, char *err, size_t errlen);

/**
 * Reads a whole file into arena (a bottom block of the file's size + 1, NUL-terminated; the
 * file may hold NUL bytes, *len counts them). One pass into the arena's free room, also for a
 * pipe; on failure the arena is as before the call.
 * @return 0; MARV_MISSION_E_IO ("scenario error: FILE: cannot open: <why>", "... read error");
 *         MARV_MISSION_E_NOMEM ("scenario error: FILE: file too large (> N bytes)", N = the
 *         largest file the arena's free room takes).
 */
int marv_mission_read_file(const char *filename, marv_arena *arena, char **text, size_t *len,
                           char *err, size_t errlen);

/**
 * Canonical JSON writer into a caller-owned buffer: buf always holds a NUL-terminated prefix
 * of the text; overflow latches when the text did not fit (what was written stays).
 */
typedef struct {
    char *buf;
    size_t len, cap;
    int overflow;
} marv_mission_writer;

/** Starts writing into buf (cap bytes; cap 0 or buf NULL: every put overflows). */
void marv_mission_wr_init(marv_mission_writer *w, char *buf, size_t cap);
void marv_mission_wr_put(marv_mission_writer *w, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
/** The shortest of %.15g/%.16g/%.17g that reads back exactly, with '.' whatever the locale. */
void marv_mission_wr_num(marv_mission_writer *w, double v);
/** [comma]"key":number */
void marv_mission_wr_key_num(marv_mission_writer *w, const char *key, double v, int comma);
/** [v0,v1,...] */
void marv_mission_wr_num_array(marv_mission_writer *w, const double *v, int n);
/** A JSON string (quotes and escapes). */
void marv_mission_wr_str(marv_mission_writer *w, const char *s);

#ifdef __cplusplus
}
#endif

#endif /* MARV_MISSION_IO_H */
