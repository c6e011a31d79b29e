/* ARM MPS2 FPGA board, application note 385 (Cortex-M3), qemu-system-arm -M mps2-an385.
 * Used only as an alternative host for the Cortex-M0+ image (armv6-m code runs unchanged on
 * an armv7-m core). Regions limited to a small part: 256 KiB flash, 32 KiB RAM. */
MEMORY
{
    FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 256K
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 32K
}
__stack_size__ = DEFINED(__stack_size__) ? __stack_size__ : 4K;
INCLUDE sections.ld
