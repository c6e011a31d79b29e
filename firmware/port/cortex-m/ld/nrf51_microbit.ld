/* BBC micro:bit v1 (Nordic nRF51822, Cortex-M0, 16 MHz), qemu-system-arm -M microbit:
 * 256 KiB flash at 0x00000000, 16 KiB RAM at 0x20000000 (the real part's sizes).
 * Hosts the Cortex-M0+ image: both cores implement armv6-m, so the instruction stream (and the
 * instruction count) is the same; the M0+ only has a shorter pipeline (fewer cycles). */
MEMORY
{
    FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 256K
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 16K
}
__stack_size__ = DEFINED(__stack_size__) ? __stack_size__ : 4K;
INCLUDE sections.ld
