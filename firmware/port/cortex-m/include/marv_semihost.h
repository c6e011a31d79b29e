/**
 * @file marv_semihost.h
 * @brief Arm semihosting (BKPT 0xAB on M-profile) output and exit, and a tiny line formatter that
 *        needs neither printf nor the heap (newlib's printf would pull in malloc).
 *
 * Semihosting only works with a debugger or an emulator attached: under qemu
 * (`-semihosting-config enable=on,target=native`) SYS_WRITE0 prints to qemu's stdout and
 * SYS_EXIT_EXTENDED ends qemu with the given exit status. On a board without a debugger the
 * BKPT instruction would stop the core (HardFault), so a real board build must not call these.
 */
#ifndef MARV_SEMIHOST_H
#define MARV_SEMIHOST_H

#include <stdint.h>

/** Write a NUL-terminated string (SYS_WRITE0). */
void marv_sh_write(const char *s);

/** End the program with exit status `code` (SYS_EXIT_EXTENDED; 0 = success). Never returns. */
void marv_sh_exit(int code) __attribute__((noreturn));

/** A line buffer for building output without printf; always NUL-terminated. */
typedef struct {
    char buf[200];
    uint32_t len;
} marv_line;

void marv_line_clear(marv_line *l);
void marv_line_str(marv_line *l, const char *s);
void marv_line_u32(marv_line *l, uint32_t v);
void marv_line_i32(marv_line *l, int32_t v);
/** Unsigned 64-bit decimal. */
void marv_line_u64(marv_line *l, uint64_t v);
/** Scientific notation with 4 significant digits, e.g. "-1.234e-05"; "nan"/"inf" handled. */
void marv_line_e(marv_line *l, float v);
/** Fixed point with `decimals` (0..6) digits after the point, for |v| < 4e9. */
void marv_line_f(marv_line *l, float v, uint32_t decimals);
/** Append "\n" and write the line through semihosting, then clear it. */
void marv_line_flush(marv_line *l);

#endif /* MARV_SEMIHOST_H */
