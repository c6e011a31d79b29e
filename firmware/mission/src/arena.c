/* Bump allocator over a caller-owned buffer. See marv_mission/arena.h. */
#include "marv_mission/arena.h"

#include <stdint.h>

static int is_pow2(size_t v) { return v != 0u && (v & (v - 1u)) == 0u; }

static void note_high_water(marv_arena *a)
{
    size_t in_use = a->used + a->top;
    if (in_use > a->high_water) {
        a->high_water = in_use;
    }
}

void marv_arena_init(marv_arena *a, void *buf, size_t cap)
{
    if (a == NULL) {
        return;
    }
    a->base = (unsigned char *)buf;
    a->cap = buf != NULL ? cap : 0u;
    a->used = 0u;
    a->top = 0u;
    a->high_water = 0u;
}

void marv_arena_reset(marv_arena *a)
{
    if (a != NULL) {
        a->used = 0u;
        a->top = 0u;
    }
}

size_t marv_arena_room(const marv_arena *a)
{
    if (a == NULL || a->base == NULL) {
        return 0u;
    }
    return a->cap - a->top - a->used; /* invariant: used + top <= cap */
}

void *marv_arena_free_space(const marv_arena *a, size_t *room)
{
    size_t r = marv_arena_room(a);
    if (room != NULL) {
        *room = r;
    }
    return r > 0u ? a->base + a->used : NULL;
}

void *marv_arena_alloc(marv_arena *a, size_t size, size_t align)
{
    size_t room, pad;
    uintptr_t at;
    if (align == 0u) {
        align = 1u;
    }
    if (a == NULL || a->base == NULL || !is_pow2(align)) {
        return NULL;
    }
    room = a->cap - a->top - a->used;
    at = (uintptr_t)(a->base + a->used);
    pad = (size_t)((align - (size_t)(at & (uintptr_t)(align - 1u))) & (align - 1u));
    if (pad > room || size > room - pad) {
        return NULL;
    }
    a->used += pad;
    {
        unsigned char *p = a->base + a->used;
        a->used += size;
        note_high_water(a);
        return p;
    }
}

int marv_arena_resize_last(marv_arena *a, void *block, size_t old_size, size_t new_size)
{
    size_t start;
    if (a == NULL || a->base == NULL || block == NULL || old_size > a->used) {
        return -1;
    }
    start = a->used - old_size;
    if ((unsigned char *)block != a->base + start) {
        return -1; /* not the last block */
    }
    if (new_size > old_size && new_size - old_size > a->cap - a->top - a->used) {
        return -1;
    }
    a->used = start + new_size;
    note_high_water(a);
    return 0;
}

void *marv_arena_alloc_top(marv_arena *a, size_t size, size_t align)
{
    size_t room, start, pad;
    if (align == 0u) {
        align = 1u;
    }
    if (a == NULL || a->base == NULL || !is_pow2(align)) {
        return NULL;
    }
    room = a->cap - a->top - a->used;
    if (size > room) {
        return NULL;
    }
    start = a->cap - a->top - size; /* offset of the block before aligning it down */
    pad = (size_t)((uintptr_t)(a->base + start) & (uintptr_t)(align - 1u));
    if (pad > room - size) {
        return NULL;
    }
    start -= pad;
    a->top = a->cap - start;
    note_high_water(a);
    return a->base + start;
}

size_t marv_arena_mark(const marv_arena *a) { return a != NULL ? a->used : 0u; }

void marv_arena_release(marv_arena *a, size_t mark)
{
    if (a != NULL && mark <= a->used) {
        a->used = mark;
    }
}

size_t marv_arena_top_mark(const marv_arena *a) { return a != NULL ? a->top : 0u; }

void marv_arena_release_top(marv_arena *a, size_t mark)
{
    if (a != NULL && mark <= a->top) {
        a->top = mark;
    }
}
