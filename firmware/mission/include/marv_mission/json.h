/**
 * @file json.h
 * @brief Small strict RFC 8259 JSON parser (no heap, no global state: the tree is built in
 *        the caller's arena), used by the mission loader and the simulator's scenario parser.
 *
 * Strictness: exactly the RFC grammar. No comments, no trailing commas, no single quotes,
 * no NaN/Infinity, no leading zeros / '+' / bare '.', no control characters in strings,
 * input must be valid UTF-8 (no BOM), \u escapes must pair surrogates correctly, duplicate
 * object keys are rejected, numbers that overflow a double are rejected, nesting is limited
 * to MARV_JSON_MAX_DEPTH. Any JSON value is accepted at the top level, with only whitespace
 * (space, tab, LF, CR) around it.
 *
 * Positions are 1-based; the column counts characters (UTF-8 sequences count as one).
 *
 * Memory: every node, string, key and array of the tree is a block of the caller's arena
 * (arena.h); nothing else is allocated and there is nothing to free: the tree lives until the
 * caller releases the arena (marv_arena_release() to the mark it took before the call, or
 * marv_arena_reset()). Arrays and objects are collected on the arena's top stack while they
 * are parsed (bounded by the document: one slot per pending element) and copied to the bottom
 * once their size is known, strings grow in place as the last bottom block: one pass, linear
 * in the input. A failed parse gives back everything it took (the arena is as before the call,
 * its high-water mark aside).
 *
 * How much (x86-64): a value is 32 bytes, an object member 32 + its key (a bottom block,
 * padded to the next value's alignment), an array item a pointer, and an open container's
 * pending elements a slot each (a member or a pointer) until it closes. The densest document,
 * "[0,0,0,...]", needs 24 bytes per byte of text (unit test); the project's scenario files
 * about 5 (docs/mission.md, "Memory").
 */
#ifndef MARV_MISSION_JSON_H
#define MARV_MISSION_JSON_H

#include <stddef.h>

#include "marv_mission/arena.h"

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
    int line, col;        /**< where the error was detected (0:0 when out of memory) */
    size_t offset;        /**< byte offset */
    int out_of_memory;    /**< 1: the arena was too small (the document may be valid) */
    char message[128];    /**< e.g. "unterminated string"; out of memory: "too large: needs
                               more than N bytes of parser memory" (N = the arena's cap) */
} marv_json_error;

/**
 * Parse len bytes of text (need not be NUL-terminated) into a tree in arena. Returns the root
 * value (valid while the arena keeps its blocks) or NULL with *err filled (err may be NULL):
 * a syntax error with its position, or out_of_memory = 1 when the arena ran out (a NULL arena
 * counts as one of 0 bytes). On failure the arena is as before the call.
 */
marv_json_value *marv_json_parse(const char *text, size_t len, marv_arena *arena,
                                 marv_json_error *err);

/** Member value of an object by key (NUL-terminated key), or NULL (also if v is no object). */
const marv_json_value *marv_json_get(const marv_json_value *obj, const char *key);

/** "null", "boolean", "number", "string", "array", "object". */
const char *marv_json_type_name(marv_json_type t);

#ifdef __cplusplus
}
#endif

#endif /* MARV_MISSION_JSON_H */
