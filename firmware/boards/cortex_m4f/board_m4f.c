/*
 * A minimal Cortex-M4F board for the size build (see firmware/PORTING.md): SysTick at 1 kHz
 * marks the control period; the CAN receive ISR pushes frames into a single-producer /
 * single-consumer ring; the main loop drains it into rig_node_rx and steps the node. The CAN
 * peripheral access (bxcan_read/bxcan_write) is a stub: a real port fills it in from the
 * vendor's register map.
 *
 * Time and timing: the board measures itself. Its clock is the SysTick count of milliseconds
 * plus the SysTick down-counter within the millisecond (core-clock resolution); each step gets
 * the measured time since the previous step as dt, and every millisecond that passed without a
 * step (the main loop was late by a whole period or more) counts as an overrun, reported with
 * rig_node_set_timing (CTRL_TELEM_TIMING, and the core's OVERRUN fault) together with the
 * worst lateness of a step after its tick.
 * Watchdog: the STM32F4 independent watchdog (IWDG, on the ~32 kHz LSI, prescaler /4, reload
 * 80: ~10 ms, 6.8..18.8 ms over the LSI's tolerance) is started before the loop and reloaded
 * once per step; a loop stuck for ~10 periods resets the MCU (its pins fall back to the
 * drive-disabled, heaters-off reset state).
 */
#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#include "rig_node.h"

#define RX_RING 32u /* frames; a power of two */
#if (RX_RING & (RX_RING - 1u)) != 0u
#error "RX_RING must be a power of two"
#endif

typedef struct {
    uint32_t id;
    uint8_t dlc;
    uint8_t data[8];
} frame_t;

static frame_t rx_ring[RX_RING];
static volatile uint32_t rx_head; /* written by the ISR */
static volatile uint32_t rx_tail; /* written by the main loop */
static volatile uint32_t rx_overflow;
static volatile uint32_t systick_ms;
static volatile bool tick_due;
static rig_node_t node;

/* ---- peripheral stubs (a real port maps these to the CAN controller) ---- */
static volatile uint32_t fake_mailbox[4];

static bool bxcan_read(frame_t *f)
{
    (void)f;
    return false;
}

static int bxcan_write(uint32_t id, const uint8_t *data, uint8_t dlc)
{
    uint32_t w[2];
    memcpy(w, data, sizeof w);
    fake_mailbox[0] = id;
    fake_mailbox[1] = dlc;
    fake_mailbox[2] = w[0];
    fake_mailbox[3] = w[1];
    return 0;
}

/* ---- interrupts ---- */
void SysTick_Handler(void);
void CAN1_RX0_IRQHandler(void);

void SysTick_Handler(void)
{
    ++systick_ms;
    tick_due = true;
}

void CAN1_RX0_IRQHandler(void)
{
    frame_t f;
    while (bxcan_read(&f)) {
        const uint32_t h = rx_head;
        if (h - rx_tail >= RX_RING) {
            ++rx_overflow;
            continue;
        }
        rx_ring[h & (RX_RING - 1u)] = f;
        rx_head = h + 1u;
    }
}

static int tx_hook(void *user, uint32_t id, const uint8_t *data, uint8_t dlc)
{
    (void)user;
    return bxcan_write(id, data, dlc);
}

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
#define CORE_HZ  168000000u

/* STM32F4 independent watchdog */
#define IWDG_KR     (*(volatile uint32_t *)0x40003000u)
#define IWDG_PR     (*(volatile uint32_t *)0x40003004u)
#define IWDG_RLR    (*(volatile uint32_t *)0x40003008u)
#define IWDG_SR     (*(volatile uint32_t *)0x4000300Cu)
#define IWDG_START  0xCCCCu
#define IWDG_ACCESS 0x5555u
#define IWDG_RELOAD 0xAAAAu
#define IWDG_PR_4   0u  /* LSI / 4 = 8 kHz */
#define IWDG_TICKS  80u /* 10 ms at 8 kHz */

static void watchdog_start(void)
{
    IWDG_KR = IWDG_START; /* also starts the LSI */
    IWDG_KR = IWDG_ACCESS;
    IWDG_PR = IWDG_PR_4;
    IWDG_RLR = IWDG_TICKS - 1u;
    for (uint32_t n = 0u; IWDG_SR != 0u && n < 100000u; ++n) {
        /* PVU/RVU: the values reach the LSI domain */
    }
    IWDG_KR = IWDG_RELOAD;
}

/* The time now: milliseconds (SysTick count) and core-clock cycles into the millisecond (the
 * down-counter's progress), read again if a tick came in between. */
static void now_read(uint32_t *ms, uint32_t *sub)
{
    uint32_t m, cvr;
    do {
        m = systick_ms;
        cvr = SYST_CVR;
    } while (m != systick_ms);
    *ms = m;
    *sub = SYST_RVR - cvr;
}

int main(void)
{
    const rig_node_io_t io = {.tx = tx_hook, .user = NULL};
    if (rig_node_init(&node, NULL, &io, false) != 0 && node.io.tx == NULL) {
        for (;;) {
        }
    }
    SYST_RVR = CORE_HZ / 1000u - 1u;
    SYST_CVR = 0u;
    SYST_CSR = 7u; /* core clock, interrupt, enable */
    watchdog_start();
    uint32_t overruns = 0u, late_max_us = 0u;
    uint32_t last_ms, last_sub;
    now_read(&last_ms, &last_sub);
    const uint32_t per = SYST_RVR + 1u; /* cycles per ms */
    const uint32_t cyc_per_us = CORE_HZ / 1000000u;
    for (;;) {
        while (!tick_due) {
            __asm volatile("wfi");
        }
        tick_due = false;
        uint32_t ms, sub;
        now_read(&ms, &sub);
        /* periods that passed without a step, and how late this one started */
        const uint32_t missed = ms - last_ms > 1u ? ms - last_ms - 1u : 0u;
        overruns = overruns > UINT32_MAX - missed ? UINT32_MAX : overruns + missed;
        const uint32_t late_us = sub / cyc_per_us;
        late_max_us = late_us > late_max_us ? late_us : late_max_us;
        /* the measured period: whole milliseconds plus the change within one (float: no
         * 64-bit arithmetic in the step; a gap over 1 s is passed as 1 s, the core's limit) */
        const uint32_t d_ms = ms - last_ms;
        const float dt_s = d_ms > 1000u
                               ? 1.0f
                               : ((float)d_ms * (float)per + (float)sub - (float)last_sub) *
                                     (1.0f / (float)CORE_HZ);
        last_ms = ms;
        last_sub = sub;
        const uint32_t now_us = ms * 1000u + late_us; /* wraps at 2^32 us like the node wants */
        while (rx_tail != rx_head) {
            const frame_t *f = &rx_ring[rx_tail & (RX_RING - 1u)];
            (void)rig_node_rx(&node, f->id, f->data, f->dlc, now_us);
            rx_tail = rx_tail + 1u;
        }
        rig_node_set_timing(&node, overruns, late_max_us, rx_overflow);
        rig_node_step(&node, now_us, dt_s);
        IWDG_KR = IWDG_RELOAD; /* the step finished */
    }
}
