/*
 * xstate_regset.c - checks the ptrace path user-mode Linux 6.1 uses for a thread's vector
 * registers, on the host, with or without tools/marvtools/uml_xstate.c preloaded.
 *
 * A traced child puts a pattern into ymm0 and stops itself (raw system calls, so no C library
 * code can touch ymm0 in between). The parent reads the child's XSTATE regset with a short
 * buffer of UML's size (2696 bytes), checks both halves of ymm0 in it, writes a new pattern
 * into them and writes the short buffer back with PTRACE_SETREGSET, as UML does; the child then
 * reports whether ymm0 holds the new pattern.
 *
 * exit 0: all of that worked; 3: the host rejected the short SETREGSET (errno printed; this
 * is the failure that makes UML 6.1 panic); 1: anything else wrong (printed); 77: no AVX.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <signal.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <sys/ptrace.h>
#include <sys/uio.h>
#include <sys/wait.h>
#include <unistd.h>

#ifndef NT_X86_XSTATE
#define NT_X86_XSTATE 0x202
#endif

#define UML_XSTATE_BYTES 2696u   /* FP_SIZE * sizeof(long) of Debian's linux.uml 6.1 */
#define XMM0_OFFSET 160u         /* FXSAVE layout: xmm0 */
#define YMM0_HI_OFFSET 576u      /* XSAVE standard layout: YMM_Hi128 component, ymm0 */

static const uint32_t FIRST = 0x13579bdfu;
static const uint32_t SECOND = 0x2468ace0u;

__attribute__((target("avx2"))) static int child(void)
{
    uint32_t in = FIRST;
    uint32_t out[8] __attribute__((aligned(32)));
    unsigned i;
    if (ptrace(PTRACE_TRACEME, 0, NULL, NULL) != 0) {
        return 10;
    }
    __asm__ volatile("vpbroadcastd %[in], %%ymm0\n\t"
                     "mov $39, %%eax\n\t"          /* getpid */
                     "syscall\n\t"
                     "mov %%rax, %%rdi\n\t"
                     "mov $19, %%esi\n\t"          /* SIGSTOP */
                     "mov $62, %%eax\n\t"          /* kill */
                     "syscall\n\t"
                     "vmovdqa %%ymm0, %[out]\n\t"
                     : [out] "=m"(out)
                     : [in] "m"(in)
                     : "rax", "rdi", "rsi", "rcx", "r11", "xmm0", "memory");
    for (i = 0; i < 8u; i++) {
        if (out[i] != SECOND) {
            return 11;
        }
    }
    return 0;
}

static int halves_are(const unsigned char *buf, uint32_t v)
{
    uint32_t w[4];
    unsigned i, k;
    const unsigned off[2] = {XMM0_OFFSET, YMM0_HI_OFFSET};
    for (k = 0; k < 2u; k++) {
        memcpy(w, buf + off[k], sizeof w);
        for (i = 0; i < 4u; i++) {
            if (w[i] != v) {
                return 0;
            }
        }
    }
    return 1;
}

int main(void)
{
    static unsigned char buf[UML_XSTATE_BYTES] __attribute__((aligned(64)));
    static unsigned char full[65536] __attribute__((aligned(64)));
    struct iovec iov;
    uint32_t w[4];
    unsigned i;
    int status = 0;
    long rc;
    int err;
    pid_t pid;

    __builtin_cpu_init();
    if (!__builtin_cpu_supports("avx2")) {
        printf("SKIP: no AVX2\n");
        return 77;
    }
    pid = fork();
    if (pid < 0) {
        perror("fork");
        return 1;
    }
    if (pid == 0) {
        _exit(child());
    }
    if (waitpid(pid, &status, 0) != pid || !WIFSTOPPED(status)) {
        printf("FAIL: the child did not stop (status 0x%x)\n", (unsigned)status);
        return 1;
    }
    iov.iov_base = full;
    iov.iov_len = sizeof full;
    if (ptrace(PTRACE_GETREGSET, pid, (void *)(uintptr_t)NT_X86_XSTATE, &iov) != 0) {
        printf("FAIL: GETREGSET (full): %s\n", strerror(errno));
        return 1;
    }
    printf("host XSAVE regset: %zu bytes; UML's buffer: %u bytes\n", iov.iov_len,
           UML_XSTATE_BYTES);
    iov.iov_base = buf;
    iov.iov_len = sizeof buf;
    if (ptrace(PTRACE_GETREGSET, pid, (void *)(uintptr_t)NT_X86_XSTATE, &iov) != 0) {
        printf("FAIL: GETREGSET (short): %s\n", strerror(errno));
        return 1;
    }
    if (!halves_are(buf, FIRST)) {
        printf("FAIL: the short GETREGSET does not hold the child's ymm0\n");
        return 1;
    }
    for (i = 0; i < 4u; i++) {
        w[i] = SECOND;
    }
    memcpy(buf + XMM0_OFFSET, w, sizeof w);
    memcpy(buf + YMM0_HI_OFFSET, w, sizeof w);
    iov.iov_base = buf;
    iov.iov_len = sizeof buf;
    rc = ptrace(PTRACE_SETREGSET, pid, (void *)(uintptr_t)NT_X86_XSTATE, &iov);
    err = errno;
    if (rc != 0) {
        printf("SETREGSET (short) rejected: errno %d (%s)\n", err, strerror(err));
        kill(pid, SIGKILL);
        waitpid(pid, &status, 0);
        return 3;
    }
    if (ptrace(PTRACE_CONT, pid, NULL, NULL) != 0 || waitpid(pid, &status, 0) != pid) {
        printf("FAIL: cannot resume the child: %s\n", strerror(errno));
        return 1;
    }
    if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
        printf("FAIL: the child's ymm0 is not what SETREGSET wrote (status 0x%x)\n",
               (unsigned)status);
        return 1;
    }
    printf("OK: short GETREGSET/SETREGSET round trip of ymm0\n");
    return 0;
}
