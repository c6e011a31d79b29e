/* Output sections shared by every board script of the Cortex-M port (INCLUDEd after MEMORY).
 * Flash: vector table, code, read-only data, the load image of .data.
 * RAM: .data (copied at reset by Reset_Handler), .bss (zeroed), then the stack region of
 * __stack_size__ bytes, growing down from __stack_top__ to __stack_limit__.
 * There is no heap: nothing defines `end`/_sbrk, so a link that needs malloc fails. */
ENTRY(Reset_Handler)

SECTIONS
{
    .isr_vector : ALIGN(128)
    {
        KEEP(*(.isr_vector))
    } > FLASH

    .text : ALIGN(4)
    {
        *(.text .text.*)
        *(.glue_7) *(.glue_7t) *(.vfp11_veneer) *(.v4_bx)
        . = ALIGN(4);
    } > FLASH

    .rodata : ALIGN(4)
    {
        *(.rodata .rodata.*)
        . = ALIGN(4);
    } > FLASH

    .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > FLASH
    .ARM.exidx :
    {
        __exidx_start = .;
        *(.ARM.exidx* .gnu.linkonce.armexidx.*)
        __exidx_end = .;
    } > FLASH

    .data : ALIGN(4)
    {
        __data_start__ = .;
        *(.data .data.*)
        . = ALIGN(4);
        __data_end__ = .;
    } > RAM AT > FLASH
    __data_load__ = LOADADDR(.data);

    .bss (NOLOAD) : ALIGN(4)
    {
        __bss_start__ = .;
        *(.bss .bss.*)
        *(COMMON)
        . = ALIGN(4);
        __bss_end__ = .;
    } > RAM

    .stack (NOLOAD) : ALIGN(8)
    {
        __stack_limit__ = .;
        . = . + __stack_size__;
        . = ALIGN(8);
        __stack_top__ = .;
    } > RAM

    /* nothing of the C library's start-up/exit machinery is used */
    /DISCARD/ : { *(.init) *(.fini) *(.init_array*) *(.fini_array*) *(.preinit_array*) }

    .ARM.attributes 0 : { *(.ARM.attributes) }
}
