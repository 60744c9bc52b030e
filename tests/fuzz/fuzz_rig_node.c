/*
 * Fuzz target: the controller node's CAN receive path and its step (rig_node_rx +
 * rig_node_step, firmware/node/rig_node.h), the code rig_ctrl and rig_sil run.
 *
 * Input: records of 12 bytes
 *   [0]     which receive ID (index into the node's table; values past it: an unknown ID)
 *   [1]     bit 7 set: DLC = bits 3..0 (a wrong length); else DLC 8
 *   [2..9]  payload
 *   [10]    bit 0: fix up the E2E fields (alive counter = next for that ID, CRC-8) so the frame
 *           gets past the E2E checks into the decoder; bit 1: run one step after the frame;
 *           bit 2: that step's dt is not finite
 *   [11]    time advance before the frame [100 us]
 * Invariants after every step (abort on violation): the outputs are finite, |motor voltage|
 * <= v_max_V, heater duties in [0, 1]; BOOT, IDLE and FAULT have the drive off and 0 V; the
 * state is a CTRL_STATE_* and every change is an edge of the supervisor's state machine; in
 * FAULT the fault word is not 0; every frame the node sends passes the E2E check and decodes
 * within the DBC ranges.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rig_node.h"
#include "fuzz_check.h"

/* alive counter of the last frame sent per CAN ID (+1 = seen) */
static uint8_t tx_alive_next[0x800];

static int decode_tx(uint32_t id, const uint8_t *d)
{
    union {
        rig_motor_t motor;
        rig_heater_t heater;
        rig_ctrl_status_t status;
        rig_telem_speed_t speed;
        rig_telem_chamber_t chamber;
        rig_telem_vib_t vib;
        rig_telem_timing_t timing;
        rig_telem_rxerr_t rxerr;
        rig_telem_sched_t sched;
    } m;
    switch (id) {
    case RIG_ID_CTRL_MOTOR:
        return rig_unpack_motor(d, &m.motor);
    case RIG_ID_CTRL_HEATER:
        return rig_unpack_heater(d, &m.heater);
    case RIG_ID_CTRL_STATUS:
        return rig_unpack_ctrl_status(d, &m.status);
    case RIG_ID_CTRL_TELEM_SPEED:
        return rig_unpack_telem_speed(d, &m.speed);
    case RIG_ID_CTRL_TELEM_CHAMBER:
        return rig_unpack_telem_chamber(d, &m.chamber);
    case RIG_ID_CTRL_TELEM_VIB:
        return rig_unpack_telem_vib(d, &m.vib);
    case RIG_ID_CTRL_TELEM_TIMING:
        return rig_unpack_telem_timing(d, &m.timing);
    case RIG_ID_CTRL_TELEM_RXERR:
        return rig_unpack_telem_rxerr(d, &m.rxerr);
    case RIG_ID_CTRL_TELEM_SCHED:
        return rig_unpack_telem_sched(d, &m.sched);
    default:
        return -1;
    }
}

static int tx_hook(void *user, uint32_t id, const uint8_t *data, uint8_t dlc)
{
    (void)user;
    CHECK(dlc == 8u);
    CHECK(data[0] == rig_e2e_frame_crc(id, data));
    CHECK(decode_tx(id, data) == 0);
    CHECK(id < sizeof tx_alive_next);
    const uint8_t a = rig_e2e_alive(data);
    if (tx_alive_next[id] != 0u) {
        CHECK(a == (uint8_t)((tx_alive_next[id] - 1u) & 0x0Fu)); /* +1 per frame, wraps */
    }
    tx_alive_next[id] = (uint8_t)(((a + 1u) & 0x0Fu) + 1u);
    return 0;
}

static bool edge_ok(uint8_t from, uint8_t to)
{
    if (from == to || to == CTRL_STATE_FAULT) {
        return true;
    }
    switch (from) {
    case CTRL_STATE_BOOT:
        return to == CTRL_STATE_IDLE;
    case CTRL_STATE_IDLE:
        return to == CTRL_STATE_RUN;
    case CTRL_STATE_RUN:
        return to == CTRL_STATE_HOLD || to == CTRL_STATE_STOP;
    case CTRL_STATE_HOLD:
        return to == CTRL_STATE_RUN || to == CTRL_STATE_STOP;
    case CTRL_STATE_STOP:
        return to == CTRL_STATE_IDLE;
    case CTRL_STATE_FAULT:
        return to == CTRL_STATE_IDLE;
    default:
        return false;
    }
}

static void check_outputs(const rig_node_t *n)
{
    const ctrl_outputs_t *o = &n->out;
    const uint8_t st = n->ctrl.sup.state;
    CHECK(st < RIG_N_CTRL_STATE);
    CHECK(isfinite(o->motor_voltage_V));
    CHECK(fabsf(o->motor_voltage_V) <= n->ctrl.cal.v_max_V);
    for (int c = 0; c < CTRL_N_CHAMBERS; c++) {
        CHECK(isfinite(o->heater_duty[c]));
        CHECK(o->heater_duty[c] >= 0.0f && o->heater_duty[c] <= 1.0f);
    }
    if (st == CTRL_STATE_BOOT || st == CTRL_STATE_IDLE || st == CTRL_STATE_FAULT) {
        CHECK(!o->drive_enable);
        CHECK(o->motor_voltage_V == 0.0f);
    }
    if (st == CTRL_STATE_FAULT) {
        CHECK(n->ctrl.sup.faults != 0u);
        CHECK(o->heater_duty[0] == 0.0f && o->heater_duty[1] == 0.0f);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static rig_node_t node;
    const rig_node_io_t io = {.tx = tx_hook, .user = NULL};
    const bool lockstep = size > 0 && (data[0] & 1u);
    ctrl_calib_t cal;
    ctrl_calib_default(&cal);
    CHECK(rig_node_init(&node, &cal, &io, lockstep) == 0);
    memset(tx_alive_next, 0, sizeof tx_alive_next);
    uint8_t alive[RIG_E2E_MAX_RX] = {0};
    uint32_t now_us = 1000u;
    uint8_t state = node.ctrl.sup.state;
    for (size_t off = 1; off + 12 <= size; off += 12) {
        const uint8_t *r = data + off;
        const size_t idx = r[0] % (rig_node_rx_spec_len + 1u);
        const uint32_t id = idx < rig_node_rx_spec_len ? rig_node_rx_spec[idx].can_id : 0x7FFu;
        const size_t dlc = (r[1] & 0x80u) ? (size_t)(r[1] & 0x0Fu) : 8u;
        uint8_t frame[16] = {0};
        memcpy(frame, r + 2, 8);
        if ((r[10] & 1u) && idx < rig_node_rx_spec_len) {
            rig_e2e_protect(id, frame, &alive[idx]);
        }
        now_us += 100u * r[11];
        const int rc = rig_node_rx(&node, id, frame, dlc, now_us);
        CHECK(rc == 0 || rc == RIG_NODE_TICK || rc < 0);
        if ((r[10] & 2u) || rc == RIG_NODE_TICK) {
            const uint32_t t = lockstep ? rig_node_tick_time_us(&node) : now_us;
            rig_node_step(&node, t, (r[10] & 4u) ? NAN : 0.001f);
            check_outputs(&node);
            CHECK(edge_ok(state, node.ctrl.sup.state));
            state = node.ctrl.sup.state;
        }
    }
    return 0;
}
