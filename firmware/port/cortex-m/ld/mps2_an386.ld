/* ARM MPS2 FPGA board, application note 386 (Cortex-M4F), as emulated by qemu-system-arm
 * -M mps2-an386. The board has 4 MiB SSRAM at 0x00000000 (code) and 4 MiB at 0x20000000 (data);
 * the regions below are limited to a typical Cortex-M4F microcontroller (512 KiB flash,
 * 128 KiB RAM, e.g. STM32F446) so that the link fails where such a part would overflow.
 * qemu loads the ELF by load (physical) address: code and the .data image at 0, RAM empty. */
MEMORY
{
    FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 512K
    RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}
__stack_size__ = DEFINED(__stack_size__) ? __stack_size__ : 8K;
INCLUDE sections.ld
