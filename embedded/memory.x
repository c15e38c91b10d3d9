/* STM32F405RG, the Cortex-M4F of QEMU's `netduinoplus2` machine: 1 MiB of
   flash at 0x0800_0000 (aliased at 0, where the core fetches its vector
   table), and the chip's 128 KiB of contiguous SRAM at 0x2000_0000 (SRAM1
   112 KiB + SRAM2 16 KiB). QEMU 7.2 maps 192 KiB there and no core-coupled
   RAM; the real chip's 64 KiB CCM at 0x1000_0000 is not used. cortex-m-rt
   puts .data and .bss at the bottom of RAM and the stack at its top,
   growing down. */
MEMORY
{
  FLASH : ORIGIN = 0x08000000, LENGTH = 1024K
  RAM   : ORIGIN = 0x20000000, LENGTH = 128K
}
