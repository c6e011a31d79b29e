/* Semihosting (BKPT 0xAB) and a printf-free line formatter. See marv_semihost.h. */
#include "marv_semihost.h"

#include <stdint.h>

#define SYS_WRITE0 0x04
#define SYS_EXIT 0x18
#define SYS_EXIT_EXTENDED 0x20
#define ADP_STOPPED_APPLICATION_EXIT 0x20026u

#if defined(MARV_NO_SEMIHOSTING)
/* A board without a debugger: BKPT would fault, so there is no output and "exit" parks the
 * processor (interrupts off, WFI for ever; a watchdog, if the board has one, resets it). */
static int sh_call(int op, const void *arg)
{
    (void)op;
    (void)arg;
    return 0;
}
#else
/* cppcheck-suppress misra-c2012-2.7 ; op and arg are the asm statement's input operands (moved to r0 and r1 for the semihosting call); cppcheck does not read asm operands */
static int sh_call(int op, const void *arg)
{
    int ret;
    __asm__ volatile("mov r0, %1\n\t"
                     "mov r1, %2\n\t"
                     "bkpt 0xAB\n\t"
                     "mov %0, r0"
                     : "=r"(ret)
                     : "r"(op), "r"(arg)
                     : "r0", "r1", "memory");
    return ret;
}
#endif

void marv_sh_write(const char *s)
{
    (void)sh_call(SYS_WRITE0, s);
}

void marv_sh_exit(int code)
{
    /* SYS_EXIT_EXTENDED takes {reason, exit code}; plain SYS_EXIT (fallback) can only say
     * success (0) or failure (1) on 32-bit targets. */
    uint32_t block[2];
    block[0] = ADP_STOPPED_APPLICATION_EXIT;
    block[1] = (uint32_t)code;
    (void)sh_call(SYS_EXIT_EXTENDED, block);
    block[0] = code == 0 ? ADP_STOPPED_APPLICATION_EXIT : 0x20023u; /* RunTimeErrorUnknown */
    (void)sh_call(SYS_EXIT, (const void *)(uintptr_t)block[0]);
#if defined(MARV_NO_SEMIHOSTING)
    __asm__ volatile("cpsid i" ::: "memory");
    for (;;) {
        __asm__ volatile("wfi");
    }
#else
    for (;;) {
        __asm__ volatile("bkpt 0x00");
    }
#endif
}

void marv_line_clear(marv_line *l)
{
    l->len = 0u;
    l->buf[0] = '\0';
}

static void put_char(marv_line *l, char ch)
{
    if (l->len + 1u < (uint32_t)sizeof(l->buf)) {
        l->buf[l->len] = ch;
        l->len++;
        l->buf[l->len] = '\0';
    }
}

void marv_line_str(marv_line *l, const char *s)
{
    const char *p = s;
    while (*p != '\0') {
        put_char(l, *p);
        p++;
    }
}

void marv_line_u64(marv_line *l, uint64_t v)
{
    uint64_t rest = v;
    char tmp[21];
    int n = 0;
    do {
        /* cppcheck-suppress misra-c2012-10.8 ; a decimal digit: the unsigned remainder/quotient is 0..9, so the int cast and '0' + digit are exact */
        tmp[n] = (char)('0' + (int)(rest % 10u));
        n++;
        rest /= 10u;
    } while (rest != 0u);
    while (n > 0) {
        put_char(l, tmp[--n]);
    }
}

void marv_line_u32(marv_line *l, uint32_t v)
{
    uint32_t rest = v;
    char tmp[11];
    int n = 0;
    do {
        /* cppcheck-suppress misra-c2012-10.8 ; a decimal digit: the unsigned remainder/quotient is 0..9, so the int cast and '0' + digit are exact */
        tmp[n] = (char)('0' + (int)(rest % 10u));
        n++;
        rest /= 10u;
    } while (rest != 0u);
    while (n > 0) {
        put_char(l, tmp[--n]);
    }
}

void marv_line_i32(marv_line *l, int32_t v)
{
    if (v < 0) {
        put_char(l, '-');
        marv_line_u32(l, (uint32_t)(-(v + 1)) + 1u);
    } else {
        marv_line_u32(l, (uint32_t)v);
    }
}

static int special(marv_line *l, float v)
{
    if (v != v) {
        marv_line_str(l, "nan");
        return 1;
    }
    if (v > 3.4e38f || v < -3.4e38f) {
        marv_line_str(l, v > 0.0f ? "inf" : "-inf");
        return 1;
    }
    return 0;
}

void marv_line_e(marv_line *l, float v)
{
    float av = v;
    int32_t e = 0;
    uint32_t m;
    if (special(l, av) != 0) {
        return;
    }
    if (av < 0.0f) {
        put_char(l, '-');
        av = -av;
    }
    if (av == 0.0f) {
        marv_line_str(l, "0.000e+00");
        return;
    }
    /* normalise to [1, 10): coarse steps first (float, enough for 4 digits) */
    /* cppcheck-suppress misra-c2012-14.1 ; float loop condition: scales the finite, non-zero |v| (special() and the zero test above took NaN, infinities and 0) by 1e-8; at most 5 passes below FLT_MAX */
    while (av >= 1e8f) {
        av *= 1e-8f;
        e += 8;
    }
    /* cppcheck-suppress misra-c2012-14.1 ; float loop condition: scales |v| (< 1e8 here) into [1, 10) by 0.1; at most 8 passes */
    while (av >= 10.0f) {
        av *= 0.1f;
        e += 1;
    }
    /* cppcheck-suppress misra-c2012-14.1 ; float loop condition: scales the non-zero |v| by 1e8; at most 6 passes above the smallest subnormal (1.4e-45) */
    while (av < 1e-7f) {
        av *= 1e8f;
        e -= 8;
    }
    /* cppcheck-suppress misra-c2012-14.1 ; float loop condition: scales |v| (>= 1e-7 here) into [1, 10) by 10; at most 7 passes */
    while (av < 1.0f) {
        av *= 10.0f;
        e -= 1;
    }
    /* cppcheck-suppress misra-c2012-10.8 ; av is in about [1, 10) after the loops above: av * 1000 + 0.5 fits uint32_t, the conversion truncates it to the rounded four-digit mantissa (10000 is handled below) */
    m = (uint32_t)(av * 1000.0f + 0.5f);
    if (m >= 10000u) {
        m /= 10u;
        e += 1;
    }
    /* cppcheck-suppress misra-c2012-10.8 ; m is in [1000, 9999] here: m / 1000u is a decimal digit, the int cast and '0' + digit are exact */
    put_char(l, (char)('0' + (int)(m / 1000u)));
    put_char(l, '.');
    /* cppcheck-suppress misra-c2012-10.8 ; a decimal digit: the unsigned remainder/quotient is 0..9, so the int cast and '0' + digit are exact */
    put_char(l, (char)('0' + (int)((m / 100u) % 10u)));
    /* cppcheck-suppress misra-c2012-10.8 ; a decimal digit: the unsigned remainder/quotient is 0..9, so the int cast and '0' + digit are exact */
    put_char(l, (char)('0' + (int)((m / 10u) % 10u)));
    /* cppcheck-suppress misra-c2012-10.8 ; a decimal digit: the unsigned remainder/quotient is 0..9, so the int cast and '0' + digit are exact */
    put_char(l, (char)('0' + (int)(m % 10u)));
    put_char(l, 'e');
    put_char(l, e < 0 ? '-' : '+');
    if (e < 0) {
        e = -e;
    }
    put_char(l, (char)('0' + (int)(e / 10)));
    put_char(l, (char)('0' + (int)(e % 10)));
}

void marv_line_f(marv_line *l, float v, uint32_t decimals)
{
    uint32_t nd = decimals;
    float av = v;
    uint32_t scale = 1u;
    uint32_t i;
    uint32_t ip;
    uint32_t fp;
    float r;
    if (special(l, av) != 0) {
        return;
    }
    if (nd > 6u) {
        nd = 6u;
    }
    for (i = 0u; i < nd; ++i) {
        scale *= 10u;
    }
    if (av < 0.0f) {
        put_char(l, '-');
        av = -av;
    }
    r = av * (float)scale + 0.5f;
    if (r >= 4.0e9f) {
        marv_line_e(l, av);
        return;
    }
    ip = (uint32_t)r / scale;
    fp = (uint32_t)r % scale;
    marv_line_u32(l, ip);
    if (nd > 0u) {
        put_char(l, '.');
        for (i = scale / 10u; i > 0u; i /= 10u) {
            /* cppcheck-suppress misra-c2012-10.8 ; a decimal digit: the unsigned remainder/quotient is 0..9, so the int cast and '0' + digit are exact */
            put_char(l, (char)('0' + (int)((fp / i) % 10u)));
        }
    }
}

void marv_line_flush(marv_line *l)
{
    put_char(l, '\n');
    marv_sh_write(l->buf);
    marv_line_clear(l);
}
