/* Sections of the DCU firmware; the memory regions come from the board's script, which includes this. */
ENTRY(Reset_Handler)
/* the stack's room: at the bottom of SRAM, below .data and .bss, so that an overflow runs off the
   bottom of SRAM into a bus fault (and the fault handler's safe state) instead of into the unit */
_stack_size = 3K;

SECTIONS
{
  .isr_vector : { . = ALIGN(4); KEEP(*(.isr_vector)) . = ALIGN(4); } > FLASH
  .text : {
    . = ALIGN(4);
    *(.text*) *(.rodata*) *(.glue_7) *(.glue_7t) *(.eh_frame)
    KEEP(*(.init)) KEEP(*(.fini))
    . = ALIGN(4);
  } > FLASH
  .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > FLASH
  .preinit_array : { PROVIDE_HIDDEN(__preinit_array_start = .); KEEP(*(.preinit_array*)) PROVIDE_HIDDEN(__preinit_array_end = .); } > FLASH
  .init_array : { PROVIDE_HIDDEN(__init_array_start = .); KEEP(*(SORT(.init_array.*))) KEEP(*(.init_array*)) PROVIDE_HIDDEN(__init_array_end = .); } > FLASH
  .fini_array : { KEEP(*(.fini_array*)) } > FLASH
  .stack (NOLOAD) : { . = ALIGN(8); _sstack = .; . = . + _stack_size; . = ALIGN(8); _estack = .; } > SRAM
  _sidata = LOADADDR(.data);
  .data : { . = ALIGN(4); _sdata = .; *(.data*) . = ALIGN(4); _edata = .; } > SRAM AT> FLASH
  .bss (NOLOAD) : { . = ALIGN(4); _sbss = .; *(.bss*) *(COMMON) . = ALIGN(4); _ebss = .; } > SRAM AT> SRAM
  ASSERT(_ebss <= ORIGIN(SRAM) + LENGTH(SRAM), "no room in SRAM")
  /* the link key lives in its own flash sector, written by scripts/flash.sh (never in the image), and the
     configuration's records in the sector below it (firmware/config_sector.hpp) */
  _key_sector = 0x080E0000;
  _config_sector = 0x080C0000;
  ASSERT(LOADADDR(.data) + SIZEOF(.data) <= _config_sector, "the image runs into the configuration's sector")
  /DISCARD/ : { *(.comment) *(.ARM.attributes) }
}
