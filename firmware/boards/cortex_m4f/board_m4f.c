/*
 * A minimal Cortex-M4F board for the size build (see firmware/PORTING.md): SysTick at 1 kHz
 * marks the control period; the CAN receive ISR pushes frames into a single-producer /
 * single-consumer ring; the main loop drains it into rig_node_rx and steps the node. The CAN
 * peripheral access (bxcan_read/bxcan_write) is a stub: a real port fills it in from the
 * vendor's register map. Time: a 1 kHz tick counter, so now_us = ticks * 1000.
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
    for (;;) {
        while (!tick_due) {
            __asm volatile("wfi");
        }
        tick_due = false;
        const uint32_t now_us = systick_ms * 1000u;
        while (rx_tail != rx_head) {
            const frame_t *f = &rx_ring[rx_tail & (RX_RING - 1u)];
            (void)rig_node_rx(&node, f->id, f->data, f->dlc, now_us);
            rx_tail = rx_tail + 1u;
        }
        rig_node_set_timing(&node, 0u, 0u, rx_overflow);
        rig_node_step(&node, now_us, 0.001f);
    }
}
