/* Symbols of the linker scripts (ld/sections.ld) that the port's C code reads: the bounds of
 * .data (its load address in flash and its place in RAM), of .bss and of the stack region.
 * Declared here once (MISRA C:2012 8.5) for src/startup.c and src/port.c; the linker defines
 * them, no C file does. Only their addresses have a meaning. */
#ifndef MARV_LD_SYMBOLS_H
#define MARV_LD_SYMBOLS_H

#include <stdint.h>

extern uint32_t __data_load__;
extern uint32_t __data_start__;
extern uint32_t __data_end__;
extern uint32_t __bss_start__;
extern uint32_t __bss_end__;
extern uint32_t __stack_limit__;
extern uint32_t __stack_top__;

#endif /* MARV_LD_SYMBOLS_H */
