/**
 * @file arena.h
 * @brief A bump allocator over a caller-owned buffer: the only memory of the JSON parser and
 *        the mission loader (firmware/ has no malloc: "state lives in structs the caller
 *        owns").
 *
 * The caller gives a buffer (a static array, a stack array, or - outside firmware/ - a
 * malloc'ed block) and keeps the marv_arena describing it. Blocks are taken from the bottom
 * of the buffer (marv_arena_alloc(), permanent until released) and, for short-lived scratch
 * data, from the top (marv_arena_alloc_top(), a stack). Nothing is freed block by block:
 * marv_arena_release() / marv_arena_release_top() go back to a mark (everything taken after
 * it is given back at once), marv_arena_reset() empties the arena.
 *
 *   +------------------------+--------------------+-------------------+
 *   | bottom blocks  (used)  |     free room      |  top stack (top)  |
 *   +------------------------+--------------------+-------------------+
 *   base                  base+used        base+cap-top          base+cap
 *
 * The last bottom block can grow or shrink in place (marv_arena_resize_last()): a string or a
 * file being read grows by what comes, without copies and without knowing its size first.
 *
 * Exhaustion is not an error of the arena: an allocation that does not fit returns NULL and
 * changes nothing; the caller reports it (the loader: "too large: needs more than N bytes of
 * parser memory"). high_water is the most of the buffer that was ever in use at once (bottom +
 * top, alignment padding included): run a program on the biggest input it must take and size
 * its buffer from that figure with a margin.
 *
 * No global state: every function works on the marv_arena it is given. Not thread-safe (one
 * arena, one user at a time). Alignments are powers of two; marv_arena_alloc(..., 0) is taken
 * as alignment 1.
 */
#ifndef MARV_MISSION_ARENA_H
#define MARV_MISSION_ARENA_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/** The arena: a view of the caller's buffer. Read the fields; change them only through the
 *  functions below. */
typedef struct {
    unsigned char *base; /**< the caller's buffer (NULL: an arena of 0 bytes) */
    size_t cap;          /**< its size, bytes */
    size_t used;         /**< bytes taken from the bottom, padding included */
    size_t top;          /**< bytes taken from the top, padding included */
    size_t high_water;   /**< the most of cap ever taken at once (used + top) */
} marv_arena;

/** For the strictest alignment of the types the loader allocates (doubles, 64-bit integers,
 *  pointers); C99 has no max_align_t. */
typedef struct {
    char c;
    union {
        long double ld;
        double d;
        long long ll;
        void *p;
        void (*fp)(void);
    } u;
} marv_arena_align_probe;

/** An alignment good for any object (a marv_mission, a marv_sim_scenario, ...). */
#define MARV_ARENA_ALIGN_MAX (offsetof(marv_arena_align_probe, u))

/** Describes buf (cap bytes) as an empty arena; buf may be NULL only with cap 0. */
void marv_arena_init(marv_arena *a, void *buf, size_t cap);

/** Gives everything back (used = top = 0); high_water is kept. */
void marv_arena_reset(marv_arena *a);

/**
 * A block of size bytes aligned to align (a power of two; 0 means 1) from the bottom, or NULL
 * when it does not fit (the arena is then unchanged), a is NULL or align is no power of two.
 * The block is not zeroed. size 0 gives a valid pointer (where the next block would start).
 */
void *marv_arena_alloc(marv_arena *a, size_t size, size_t align);

/**
 * Changes the size of the most recent bottom block (old_size bytes at block, which must end
 * where the next block would start) to new_size, in place: growing it takes from the free room,
 * shrinking gives back. Returns 0, or -1 (arena unchanged) when block is not the last one or
 * the room is too small.
 */
int marv_arena_resize_last(marv_arena *a, void *block, size_t old_size, size_t new_size);

/**
 * A scratch block from the top (aligned to align, as marv_arena_alloc()), or NULL. Top blocks
 * form a stack: marv_arena_release_top() to a mark gives back every block taken after it.
 */
void *marv_arena_alloc_top(marv_arena *a, size_t size, size_t align);

/** The bottom's mark (bytes in use there) and going back to it: every bottom block taken since
 *  is given back (its memory may be reused). A mark above the current one is ignored. */
size_t marv_arena_mark(const marv_arena *a);
void marv_arena_release(marv_arena *a, size_t mark);

/** The same for the top stack. */
size_t marv_arena_top_mark(const marv_arena *a);
void marv_arena_release_top(marv_arena *a, size_t mark);

/** Free room: the size of the largest block of alignment 1 that would fit now. */
size_t marv_arena_room(const marv_arena *a);

/**
 * Where the free room starts (the next bottom block of alignment 1), its size in *room (may
 * be NULL); NULL when there is none. A caller may write up to *room bytes there and then take
 * what it wrote with marv_arena_alloc(a, n, 1), which returns this same pointer: data whose
 * size is known only once it has been stored (a file being read) fills the room first and
 * then counts as exactly its size. Any other allocation before that may overwrite it.
 */
void *marv_arena_free_space(const marv_arena *a, size_t *room);

#ifdef __cplusplus
}
#endif

#endif /* MARV_MISSION_ARENA_H */
