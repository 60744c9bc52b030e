/*
 * Instruction counting for `make bench-firmware` on the emulated Cortex-M4F: the hooks that
 * firmware/bench/bench_fw.c calls around its measured calls.
 *
 * Timer 0 of the MPS2 (CMSDK APB timer, 32-bit down-counter at the 25 MHz system clock)
 * runs free. Under `qemu-system-arm -icount shift=0` the virtual clock advances exactly 1 ns
 * per executed instruction, so one timer count is 40 instructions; bench_report measures that
 * ratio itself on a loop of known length (two instructions per pass) instead of assuming it,
 * and prints the counts of each measured kind:
 *   bench-m4f node COUNTS core COUNTS calibration INSTRUCTIONS_PER_COUNT
 * Without -icount the figures are host time and mean nothing (the report says so when the
 * calibration is not a whole number).
 */
#include <stdint.h>
#include <stdio.h>

#define TIMER0_CTRL   (*(volatile uint32_t *)0x40000000u)
#define TIMER0_VALUE  (*(volatile uint32_t *)0x40000004u)
#define TIMER0_RELOAD (*(volatile uint32_t *)0x40000008u)
#define CAL_PASSES    1000000u

void bench_begin(int which);
void bench_end(int which);
void bench_report(void);

static uint32_t start[2];
static uint32_t counts[2];
static int running;

static void timer_start(void)
{
    if (!running) {
        TIMER0_RELOAD = 0xFFFFFFFFu;
        TIMER0_VALUE = 0xFFFFFFFFu;
        TIMER0_CTRL = 1u; /* enable, no interrupt */
        running = 1;
    }
}

void bench_begin(int which)
{
    timer_start();
    start[which & 1] = TIMER0_VALUE;
}

void bench_end(int which)
{
    counts[which & 1] += start[which & 1] - TIMER0_VALUE; /* down-counter, wraps modulo 2^32 */
}

void bench_report(void)
{
    timer_start();
    uint32_t n = CAL_PASSES;
    const uint32_t t0 = TIMER0_VALUE;
    __asm volatile("1: subs %0, %0, #1\n bne 1b" : "+r"(n) : : "cc");
    const uint32_t t1 = TIMER0_VALUE;
    const uint32_t cal_counts = t0 - t1;
    printf("bench-m4f node %lu core %lu calibration %lu/%lu\n", (unsigned long)counts[0],
           (unsigned long)counts[1], (unsigned long)(2u * CAL_PASSES), (unsigned long)cal_counts);
}
