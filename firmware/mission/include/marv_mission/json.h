/**
 * @file json.h
 * @brief Small strict RFC 8259 JSON parser (host code; uses malloc, no global state), used by
 *        the mission loader and the simulator's scenario parser.
 *
 * Strictness: exactly the RFC grammar. No comments, no trailing commas, no single quotes,
 * no NaN/Infinity, no leading zeros / '+' / bare '.', no control characters in strings,
 * input must be valid UTF-8 (no BOM), \u escapes must pair surrogates correctly, duplicate
 * object keys are rejected, numbers that overflow a double are rejected, nesting is limited
 * to MARV_JSON_MAX_DEPTH. Any JSON value is accepted at the top level, with only whitespace
 * (space, tab, LF, CR) around it.
 *
 * Positions are 1-based; the column counts characters (UTF-8 sequences count as one).
 */
#ifndef MARV_MISSION_JSON_H
#define MARV_MISSION_JSON_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

#define MARV_JSON_MAX_DEPTH 128

typedef enum {
    MARV_JSON_NULL = 0,
    MARV_JSON_BOOL,
    MARV_JSON_NUMBER,
    MARV_JSON_STRING,
    MARV_JSON_ARRAY,
    MARV_JSON_OBJECT
} marv_json_type;

typedef struct marv_json_value marv_json_value;

typedef struct {
    char *key;            /**< decoded UTF-8, NUL-terminated (may contain NUL if \u0000) */
    size_t key_len;
    int line, col;        /**< position of the key's opening quote */
    marv_json_value *value;
} marv_json_member;

struct marv_json_value {
    marv_json_type type;
    int line, col;        /**< position of the value's first character */
    union {
        int boolean;
        double number;
        struct {
            char *s;      /**< decoded UTF-8, NUL-terminated */
            size_t len;
        } string;
        struct {
            marv_json_value **items;
            size_t count;
        } array;
        struct {
            marv_json_member *members;  /**< in document order */
            size_t count;
        } object;
    } u;
};

typedef struct {
    int line, col;        /**< where the error was detected (0:0 for out of memory) */
    size_t offset;        /**< byte offset */
    char message[128];
} marv_json_error;

/**
 * Parse len bytes of text (need not be NUL-terminated). Returns the root value (free with
 * marv_json_free()) or NULL with *err filled (err may be NULL).
 */
marv_json_value *marv_json_parse(const char *text, size_t len, marv_json_error *err);

/** Free a tree returned by marv_json_parse() (NULL is fine). */
void marv_json_free(marv_json_value *v);

/** Member value of an object by key (NUL-terminated key), or NULL (also if v is no object). */
const marv_json_value *marv_json_get(const marv_json_value *obj, const char *key);

/** "null", "boolean", "number", "string", "array", "object". */
const char *marv_json_type_name(marv_json_type t);

#ifdef __cplusplus
}
#endif

#endif /* MARV_MISSION_JSON_H */
