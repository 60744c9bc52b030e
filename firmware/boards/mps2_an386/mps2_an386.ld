/* Memory map of the Arm MPS2 board with the AN386 Cortex-M4 image, as QEMU's -M mps2-an386
 * models it: 4 MiB ZBT SSRAM1 at 0x00000000 (code, the vector table at its start) and 4 MiB
 * SSRAM2/3 at 0x20000000 (data). Used by the emulated-target tests and make bench-firmware;
 * the product image (boards/cortex_m4f/rig_m4f.ld) has a flash/SRAM map instead. */
ENTRY(Reset_Handler)

MEMORY
{
    CODE (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
    RAM  (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

STACK_SIZE = 0x10000;

SECTIONS
{
    .isr_vector : { KEEP(*(.isr_vector)) } > CODE
    .text :
    {
        *(.text*)
        *(.glue_7) *(.glue_7t) *(.eh_frame)
        KEEP(*(.init)) KEEP(*(.fini))
    } > CODE
    .rodata : { *(.rodata*) } > CODE
    .ARM.exidx : { *(.ARM.exidx* .gnu.linkonce.armexidx.*) } > CODE
    _sidata = LOADADDR(.data);
    .data :
    {
        _sdata = .;
        *(.data*)
        . = ALIGN(4);
        _edata = .;
    } > RAM AT > CODE
    .bss (NOLOAD) :
    {
        _sbss = .;
        *(.bss*) *(COMMON)
        . = ALIGN(4);
        _ebss = .;
    } > RAM
    /* newlib's heap (stdio buffers) grows up from end; the stack sits at the top of RAM */
    end = _ebss;
    _end = _ebss;
    _estack = ORIGIN(RAM) + LENGTH(RAM);
    __stack = _estack;
    ASSERT(_ebss + STACK_SIZE <= _estack, "mps2_an386: no room for the stack")
}
