/*
 * Start-up for the emulated Cortex-M4F target of the tests and the benchmark: QEMU's
 * `-M mps2-an386` (Arm MPS2 FPGA board with the AN386 Cortex-M4 image; mps2_an386.ld has its
 * memory map). Programs run under `qemu-system-arm -M mps2-an386 -semihosting`: newlib's
 * rdimon library turns stdio and exit() into semihosting calls, so a test's output reaches
 * the host's stdout and the exit status of main() becomes qemu's exit status.
 *
 * Reset: copy .data, zero .bss, enable the FPU (CP10/CP11 full access in CPACR; code built
 * with -mfloat-abi=hard faults on its first float instruction without this), open the
 * semihosting stdio handles, exit(main(argc, argv)) with the command line that semihosting
 * hands over (qemu: the -kernel file and the words of -append). A fault prints its name and
 * the faulting PC and exits with status 3, so a crashing test fails at once instead of
 * hanging qemu.
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;
extern void initialise_monitor_handles(void); /* newlib rdimon: semihosting stdio */
int main(int argc, char **argv);
void Reset_Handler(void);
void mps2_fault(const uint32_t *frame, uint32_t exc_return, const char *what);

#define SCB_CPACR (*(volatile uint32_t *)0xE000ED88u)
#define SCB_CFSR  (*(volatile uint32_t *)0xE000ED28u)
#define SCB_HFSR  (*(volatile uint32_t *)0xE000ED2Cu)

#define SYS_GET_CMDLINE 0x15
#define MAX_ARGS        8

static int semihost(int op, void *arg)
{
    register int r0 __asm("r0") = op;
    register void *r1 __asm("r1") = arg;
    __asm volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

/* argv from the semihosting command line, split at spaces */
static int command_line(char **argv)
{
    static char line[256];
    struct {
        char *buf;
        int len;
    } block = {line, (int)sizeof line - 1};
    int argc = 0;
    if (semihost(SYS_GET_CMDLINE, &block) != 0) {
        return 0;
    }
    line[block.len] = '\0';
    for (char *p = line; *p != '\0' && argc < MAX_ARGS;) {
        while (*p == ' ') {
            *p++ = '\0';
        }
        if (*p != '\0') {
            argv[argc++] = p;
        }
        while (*p != '\0' && *p != ' ') {
            ++p;
        }
    }
    return argc;
}

void Reset_Handler(void)
{
    const uint32_t *src = &_sidata;
    for (uint32_t *dst = &_sdata; dst < &_edata;) {
        *dst++ = *src++;
    }
    for (uint32_t *dst = &_sbss; dst < &_ebss;) {
        *dst++ = 0u;
    }
    SCB_CPACR |= (0xFu << 20); /* CP10, CP11: full access to the FPU */
    __asm volatile("dsb\n isb" ::: "memory");
    initialise_monitor_handles();
    static char *argv[MAX_ARGS + 1];
    const int argc = command_line(argv);
    exit(main(argc, argv));
}

/* frame: the exception stack frame (r0-r3, r12, lr, pc, xpsr) */
void mps2_fault(const uint32_t *frame, uint32_t exc_return, const char *what)
{
    (void)exc_return;
    printf("\n%s at pc 0x%08lx (CFSR 0x%08lx HFSR 0x%08lx)\n", what, (unsigned long)frame[6],
           (unsigned long)SCB_CFSR, (unsigned long)SCB_HFSR);
    exit(3);
}

/* Pick the stack the fault was taken on and hand the frame to mps2_fault. */
#define FAULT_HANDLER(name, text)                                                                  \
    static const char name##_text[] = text;                                                        \
    __attribute__((naked)) void name(void);                                                        \
    __attribute__((naked)) void name(void)                                                         \
    {                                                                                              \
        __asm volatile("tst lr, #4\n ite eq\n mrseq r0, msp\n mrsne r0, psp\n mov r1, lr\n"        \
                       "ldr r2, =%c0\n b mps2_fault\n" ::"i"(name##_text));                        \
    }

FAULT_HANDLER(HardFault_Handler, "HardFault")
FAULT_HANDLER(MemManage_Handler, "MemManage fault")
FAULT_HANDLER(BusFault_Handler, "BusFault")
FAULT_HANDLER(UsageFault_Handler, "UsageFault")
FAULT_HANDLER(Default_Handler, "unexpected interrupt")

void NMI_Handler(void) __attribute__((weak, alias("Default_Handler")));
void SVC_Handler(void) __attribute__((weak, alias("Default_Handler")));
void PendSV_Handler(void) __attribute__((weak, alias("Default_Handler")));
void SysTick_Handler(void) __attribute__((weak, alias("Default_Handler")));

/* Cortex-M core vectors; the AN386's device interrupts are not used. */
__attribute__((section(".isr_vector"), used)) static void (*const vectors[16])(void) = {
    [0] = (void (*)(void))(uintptr_t)&_estack,
    [1] = Reset_Handler,
    [2] = NMI_Handler,
    [3] = HardFault_Handler,
    [4] = MemManage_Handler,
    [5] = BusFault_Handler,
    [6] = UsageFault_Handler,
    [11] = SVC_Handler,
    [14] = PendSV_Handler,
    [15] = SysTick_Handler,
};
