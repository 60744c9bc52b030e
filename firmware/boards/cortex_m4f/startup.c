/* Cortex-M4F startup for the size build: vector table, .data/.bss init, FPU enable. */
#include <stdint.h>

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;
int main(void);
void Reset_Handler(void);
void Default_Handler(void);
void SysTick_Handler(void);
void CAN1_RX0_IRQHandler(void);

void Default_Handler(void)
{
    for (;;) {
    }
}

void NMI_Handler(void) __attribute__((weak, alias("Default_Handler")));
void HardFault_Handler(void) __attribute__((weak, alias("Default_Handler")));

#define SCB_CPACR (*(volatile uint32_t *)0xE000ED88u)

void Reset_Handler(void)
{
    uint32_t *src = &_sidata;
    for (uint32_t *dst = &_sdata; dst < &_edata;) {
        *dst++ = *src++;
    }
    for (uint32_t *dst = &_sbss; dst < &_ebss;) {
        *dst++ = 0u;
    }
    SCB_CPACR |= (0xFu << 20); /* CP10, CP11 full access: the FPU */
    __asm volatile("dsb\n isb");
    (void)main();
    for (;;) {
    }
}

/* Cortex-M core vectors + the two device interrupts the board uses (positions of an
 * STM32F4: SysTick at 15, CAN1_RX0 at 16 + 20). */
__attribute__((section(".isr_vector"), used)) static void (*const vectors[16 + 21])(void) = {
    [0] = (void (*)(void))(uintptr_t)&_estack,
    [1] = Reset_Handler,
    [2] = NMI_Handler,
    [3] = HardFault_Handler,
    [15] = SysTick_Handler,
    [16 + 20] = CAN1_RX0_IRQHandler,
};
