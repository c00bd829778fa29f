/*
 * mps2_an386.ld - the replay image on QEMU's mps2-an386 (Arm MPS2 + AN386, Cortex-M4F).
 *
 * QEMU's memory map of the board (qemu-system-arm -M mps2-an386, `info mtree`):
 *   0x00000000-0x003fffff  ZBT SSRAM1, 4 MB: the code memory; the vector table
 *                          is read from address 0 at reset (VTOR = 0)
 *   0x00400000-0x007fffff  alias of SSRAM1
 *   0x01000000-0x01003fff  block RAM, 16 KB (+ 3 aliases)
 *   0x20000000-0x203fffff  ZBT SSRAM2/3, 4 MB: data
 *   0x21000000-0x21ffffff  PSRAM, 16 MB
 * The image uses SSRAM1 as "FLASH" (read-only: vectors, code, constants, the
 * load image of .data) and SSRAM2/3 as "RAM" (.data, .bss, the stack). The
 * regions are the board's sizes; the 64 KB flash target is checked on the
 * section sizes (benchmarks/firmware_report.py, tests/test_firmware.py), not here.
 *
 * The recorded sequence (replay_data.h: replay_meas, replay_ref, replay_t,
 * replay_params) is kept in its own output section .replay, so that its size
 * can be told apart from the controller's. It is selected by its input section's
 * name, .replay (firmware/make_replay.py: SECTION, a section attribute), not by
 * the objects' names: with LTO the link's ltrans object names its sections as
 * it pleases.
 */
ENTRY(Reset_Handler)

MEMORY
{
  FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

/* main stack, painted at reset and measured at the end of the replay; firmware.mk sets
   its size (--defsym=STACK_SIZE=$(FW_STACK)) */
STACK_SIZE = DEFINED(STACK_SIZE) ? STACK_SIZE : 0x4000;

SECTIONS
{
  .isr_vector :
  {
    KEEP(*(.isr_vector))
  } > FLASH

  .text :
  {
    . = ALIGN(4);
    *(.text.Reset_Handler)
    *(.text .text.* .gnu.linkonce.t.*)
    *(.glue_7 .glue_7t .vfp11_veneer .v4_bx)
    KEEP(*(.init))
    KEEP(*(.fini))
    . = ALIGN(4);
  } > FLASH

  /* the recorded measurements, references, times and parameters */
  .replay :
  {
    . = ALIGN(4);
    *(.replay .replay.*)
    . = ALIGN(4);
  } > FLASH

  .rodata :
  {
    . = ALIGN(4);
    *(.rodata .rodata.* .gnu.linkonce.r.*)
    . = ALIGN(4);
  } > FLASH

  .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > FLASH
  .ARM.exidx :
  {
    __exidx_start = .;
    *(.ARM.exidx* .gnu.linkonce.armexidx.*)
    __exidx_end = .;
  } > FLASH

  .data :
  {
    . = ALIGN(4);
    __data_start = .;
    *(.data .data.* .gnu.linkonce.d.*)
    . = ALIGN(4);
    __data_end = .;
  } > RAM AT > FLASH
  __data_load = LOADADDR(.data);

  .bss (NOLOAD) :
  {
    . = ALIGN(4);
    __bss_start = .;
    *(.bss .bss.* .gnu.linkonce.b.* COMMON)
    . = ALIGN(4);
    __bss_end = .;
  } > RAM

  .stack (NOLOAD) :
  {
    . = ALIGN(8);
    __stack_limit = .;
    . = . + STACK_SIZE;
    . = ALIGN(8);
    __stack_top = .;
  } > RAM

  /* No heap: no `end` symbol and no _sbrk, so anything that would pull in malloc
     (printf, ...) fails to link instead of slipping in. */

  .ARM.attributes 0 : { KEEP(*(.ARM.attributes)) }
  /DISCARD/ : { *(.note.GNU-stack) *(.gnu_debuglink) }
}
