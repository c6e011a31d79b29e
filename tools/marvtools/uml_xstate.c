/*
 * uml_xstate.c - an LD_PRELOAD shim that lets Debian's user-mode Linux 6.1 (linux.uml) run on
 * hosts whose XSAVE area is larger than UML 6.1's own FP buffer (AMX, some AVX-512 CPUs).
 *
 * The problem: UML saves and restores a guest thread's FP/SIMD state with
 * ptrace(PTRACE_GETREGSET / PTRACE_SETREGSET, pid, NT_X86_XSTATE, iov) and an iov of its own
 * compile-time size (2696 bytes in Debian's 6.1 build). The host kernel truncates a GETREGSET
 * to that size without complaint, but rejects a SETREGSET whose length is not exactly the
 * host's full XSAVE size (11008 bytes with AMX's tile data) with EFAULT, and UML then panics at
 * its first user process: "userspace - ptrace set fp regs failed, errno = 14". (Upstream UML
 * later sized the buffer from CPUID; Debian 12's 6.1 has not got that.)
 *
 * The fix here: for exactly those two requests, go through a buffer of the host's full size
 * (learnt from the kernel itself: a GETREGSET with a 64-KiB iov returns the regset's real
 * length in iov_len):
 *   GETREGSET: read the full state, give the caller the first iov_len bytes (what the host
 *              would have done);
 *   SETREGSET: read the thread's current full state, overlay the caller's iov_len bytes (the
 *              legacy area, the XSAVE header and every component UML knows), write it back
 *              with the full size. Components beyond UML's buffer (AMX tiles, which no guest
 *              process can enable) keep the thread's current contents.
 * Every other ptrace request goes unchanged to the C library's ptrace. Host signals are
 * blocked while the shared buffer is in use, so a signal handler of UML that reaches the same
 * path cannot interleave with it (UML's kernel runs on one host thread).
 *
 * Built by marvtools/guest.py (cc -shared -fPIC) only when a plain boot of linux.uml panics
 * this way; see docs/bus-guest.md.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <pthread.h>
#include <signal.h>
#include <stdarg.h>
#include <stddef.h>
#include <string.h>
#include <sys/ptrace.h>
#include <sys/syscall.h>
#include <sys/types.h>
#include <sys/uio.h>
#include <unistd.h>

#ifndef NT_X86_XSTATE
#define NT_X86_XSTATE 0x202
#endif

#define XSTATE_BUF_MAX 65536u
#define XSAVE_HDR_END 576u /* legacy FXSAVE area (512) + XSAVE header (64) */

typedef long (*ptrace_fn)(enum __ptrace_request, ...);

static ptrace_fn real_ptrace;
static unsigned char xbuf[XSTATE_BUF_MAX] __attribute__((aligned(64)));

__attribute__((constructor)) static void uml_xstate_init(void)
{
    void *sym = dlsym(RTLD_NEXT, "ptrace");
    if (sym != NULL && sizeof sym == sizeof real_ptrace) {
        memcpy(&real_ptrace, &sym, sizeof sym);     /* POSIX: object to function pointer */
    }
}

/* The raw system call, for the two XSTATE requests only (their result is the return value,
 * unlike PEEK*, whose calling convention the C library's wrapper implements). */
static long raw_ptrace(enum __ptrace_request req, pid_t pid, void *addr, void *data)
{
    return syscall(SYS_ptrace, (long)req, (long)pid, addr, data);
}

static long fwd_ptrace(enum __ptrace_request req, pid_t pid, void *addr, void *data)
{
    if (real_ptrace == NULL) { /* no C library ptrace to forward to: never with glibc */
        errno = ENOSYS;
        return -1;
    }
    return real_ptrace(req, pid, addr, data);
}

static long xstate_regset(enum __ptrace_request req, pid_t pid, struct iovec *user)
{
    sigset_t all, old;
    struct iovec full;
    long rc;
    int saved;

    sigfillset(&all);
    if (pthread_sigmask(SIG_SETMASK, &all, &old) != 0) {
        return -1;
    }
    full.iov_base = xbuf;
    full.iov_len = XSTATE_BUF_MAX;
    rc = raw_ptrace(PTRACE_GETREGSET, pid, (void *)(unsigned long)NT_X86_XSTATE, &full);
    if (rc == 0) {
        /* full.iov_len is now the host's XSAVE size */
        size_t n = user->iov_len < full.iov_len ? user->iov_len : full.iov_len;
        if (req == PTRACE_GETREGSET) {
            memcpy(user->iov_base, xbuf, n);
            user->iov_len = n;
        } else if (user->iov_len == full.iov_len) {
            rc = raw_ptrace(PTRACE_SETREGSET, pid, (void *)(unsigned long)NT_X86_XSTATE, user);
        } else {
            memcpy(xbuf, user->iov_base, n);
            rc = raw_ptrace(PTRACE_SETREGSET, pid, (void *)(unsigned long)NT_X86_XSTATE,
                            &full);
        }
    }
    saved = errno;
    (void)pthread_sigmask(SIG_SETMASK, &old, NULL);
    errno = saved;
    return rc;
}

long ptrace(enum __ptrace_request req, ...)
{
    va_list ap;
    pid_t pid;
    void *addr;
    void *data;

    va_start(ap, req);
    pid = va_arg(ap, pid_t);
    addr = va_arg(ap, void *);
    data = va_arg(ap, void *);
    va_end(ap);

    if ((req == PTRACE_GETREGSET || req == PTRACE_SETREGSET) &&
        (unsigned long)addr == NT_X86_XSTATE && data != NULL) {
        const size_t len = ((struct iovec *)data)->iov_len;
        /* only what UML asks: at least the legacy area and the XSAVE header, whole 8-byte
         * words; any other length goes to the kernel, which judges it as it always does */
        if (len >= XSAVE_HDR_END && len % 8u == 0u && len < XSTATE_BUF_MAX) {
            return xstate_regset(req, pid, (struct iovec *)data);
        }
    }
    return fwd_ptrace(req, pid, addr, data);
}
