/*
 * xstate_threads.c - two threads of one process each keep their own value in ymm0 (and in
 * zmm16, where the CPU has AVX-512) while they hand the CPU to each other with sched_yield
 * (a raw system call, so no C library code touches the registers). Run inside a guest, it
 * checks that the guest kernel saves and restores every thread's vector registers (under
 * user-mode Linux that is the ptrace XSTATE path of tools/marvtools/uml_xstate.c).
 *
 * Prints "<reg>: switches S checks C bad B1 B2", S counting the times the other thread ran
 * in between (seen through a shared "last to run" marker, so it measures real interleaving);
 * exit 0 when no check saw another thread's value, 1 otherwise, 77 without AVX2.
 */
#define _GNU_SOURCE
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>

#define ROUNDS 4000000L
#define YIELD_EVERY 1024L

struct worker {
    uint32_t value;
    int avx512;
    int id;
    long checks;
    long bad;
    long switches;
};

static volatile int go;
static volatile int last_to_run; /* id of the thread that checked last */

static inline void note_turn(struct worker *w)
{
    if (last_to_run != w->id) {
        last_to_run = w->id;
        w->switches++;
    }
}

static inline void raw_yield(void)
{
    long nr = 24; /* sched_yield */
    __asm__ volatile("syscall" : "+a"(nr) : : "rcx", "r11", "memory");
}

__attribute__((target("avx2"))) static void run_ymm(struct worker *w)
{
    uint32_t out[8] __attribute__((aligned(32)));
    long i;
    __asm__ volatile("vpbroadcastd %0, %%ymm0" : : "m"(w->value) : "xmm0");
    for (i = 0; i < ROUNDS; i++) {
        __asm__ volatile("vmovdqa %%ymm0, %0" : "=m"(out) : : "memory");
        w->checks++;
        note_turn(w);
        if (out[0] != w->value || out[7] != w->value) {
            w->bad++;
            __asm__ volatile("vpbroadcastd %0, %%ymm0" : : "m"(w->value) : "xmm0");
        }
        if (i % YIELD_EVERY == 0) {
            raw_yield();
        }
    }
}

__attribute__((target("avx512f"))) static void run_zmm(struct worker *w)
{
    uint32_t out[16] __attribute__((aligned(64)));
    long i;
    __asm__ volatile("vpbroadcastd %0, %%zmm16" : : "m"(w->value) : "xmm16");
    for (i = 0; i < ROUNDS; i++) {
        __asm__ volatile("vmovdqa32 %%zmm16, %0" : "=m"(out) : : "memory");
        w->checks++;
        note_turn(w);
        if (out[0] != w->value || out[15] != w->value) {
            w->bad++;
            __asm__ volatile("vpbroadcastd %0, %%zmm16" : : "m"(w->value) : "xmm16");
        }
        if (i % YIELD_EVERY == 0) {
            raw_yield();
        }
    }
}

static void *worker_main(void *p)
{
    struct worker *w = p;
    while (!go) {
        raw_yield();
    }
    if (w->avx512) {
        run_zmm(w);
    } else {
        run_ymm(w);
    }
    return NULL;
}

int main(void)
{
    struct worker w[2] = {{0x11111111u, 0, 1, 0, 0, 0}, {0x22222222u, 0, 2, 0, 0, 0}};
    pthread_t t[2];
    int pass, i, avx512;

    __builtin_cpu_init();
    if (!__builtin_cpu_supports("avx2")) {
        printf("SKIP: no AVX2\n");
        return 77;
    }
    avx512 = __builtin_cpu_supports("avx512f") ? 1 : 0;
    for (pass = 0; pass <= avx512; pass++) {
        for (i = 0; i < 2; i++) {
            w[i].avx512 = pass;
            w[i].checks = 0;
            w[i].bad = 0;
            w[i].switches = 0;
        }
        go = 0;
        for (i = 0; i < 2; i++) {
            if (pthread_create(&t[i], NULL, worker_main, &w[i]) != 0) {
                printf("FAIL: pthread_create\n");
                return 1;
            }
        }
        go = 1;
        for (i = 0; i < 2; i++) {
            pthread_join(t[i], NULL);
        }
        printf("%s: switches %ld checks %ld bad %ld %ld\n", pass ? "zmm16" : "ymm0",
               w[0].switches + w[1].switches, w[0].checks + w[1].checks, w[0].bad, w[1].bad);
        if (w[0].bad != 0 || w[1].bad != 0) {
            return 1;
        }
    }
    return 0;
}
