/* The invariant check of the fuzz harnesses: a violated one prints a clear line and aborts, so
 * libFuzzer (and the replay driver's sanitizer runtime) reports it as a crash with the input
 * that caused it. Not part of the firmware. */
#ifndef MARV_FUZZ_CHECK_H
#define MARV_FUZZ_CHECK_H

#include <stdio.h>
#include <stdlib.h>

#define FUZZ_CHECK(cond, ...)                                                                  \
    do {                                                                                       \
        if (!(cond)) {                                                                         \
            fprintf(stderr, "\nFUZZ INVARIANT VIOLATED at %s:%d: %s\n  ", __FILE__, __LINE__,  \
                    #cond);                                                                    \
            fprintf(stderr, __VA_ARGS__);                                                      \
            fprintf(stderr, "\n");                                                             \
            fflush(stderr);                                                                    \
            abort();                                                                           \
        }                                                                                      \
    } while (0)

#endif /* MARV_FUZZ_CHECK_H */
