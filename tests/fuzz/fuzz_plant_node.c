/*
 * Fuzz target: the HIL plant node's frame handler (hil_node_on_frame + hil_node_end_tick,
 * hil_plant/node/node.h), what build/hil_plant runs for every frame from the controller.
 *
 * Input: a mode byte (bit 0: real time, else lockstep; bits 1..3: lost_after_misses - 1),
 * then records of 12 bytes
 *   [0]     frame: 0 CTRL_MOTOR, 1 CTRL_HEATER, 2 CTRL_STATUS, else an unknown ID
 *   [1]     bit 7 set: DLC = bits 3..0; else DLC 8
 *   [2..9]  payload
 *   [10]    bit 0: fix up the E2E fields (alive counter, CRC-8); bit 1: write the node's
 *           current tick + (int8)[11] / 16 into the payload's Tick (so the frame can be for
 *           the current tick), bit 2: end the tick after the frame
 *   [11]    time advance before the frame [50 us]
 * Invariants: every frame is counted exactly once (rx_frames = accepted + rejected); the
 * return value is 0 or a HIL_NODE_REJ_* reason; after every tick the actuators are finite,
 * |motor voltage| <= HIL_NODE_V_MAX_V, duties in [0, 1], 0 V when the drive is off, all zero
 * while the controller is lost or was never heard.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "node.h"
#include "rig_proto.h"
#include "fuzz_check.h"

static const uint32_t IDS[3] = {RIG_ID_CTRL_MOTOR, RIG_ID_CTRL_HEATER, RIG_ID_CTRL_STATUS};

/* Tick sits in the same place for CTRL_MOTOR and CTRL_HEATER: found by packing a known one. */
static void set_tick(uint32_t id, uint8_t *frame, uint16_t tick)
{
    if (id == RIG_ID_CTRL_MOTOR) {
        rig_motor_t m;
        if (rig_unpack_motor(frame, &m) == 0) {
            uint8_t alive = rig_e2e_alive(frame);
            m.tick = tick;
            rig_pack_motor(&m, &alive, frame);
        }
    } else if (id == RIG_ID_CTRL_HEATER) {
        rig_heater_t h;
        if (rig_unpack_heater(frame, &h) == 0) {
            uint8_t alive = rig_e2e_alive(frame);
            h.tick = tick;
            rig_pack_heater(&h, &alive, frame);
        }
    }
}

static void check_actuators(const hil_node_t *n, const plant_actuators_t *u)
{
    CHECK(isfinite(u->motor_voltage_V) && isfinite(u->heater_duty_a) && isfinite(u->heater_duty_b));
    CHECK(fabs(u->motor_voltage_V) <= HIL_NODE_V_MAX_V);
    CHECK(u->heater_duty_a >= 0.0 && u->heater_duty_a <= 1.0);
    CHECK(u->heater_duty_b >= 0.0 && u->heater_duty_b <= 1.0);
    if (n->lost || !n->heard_controller) {
        CHECK(u->motor_voltage_V == 0.0 && u->heater_duty_a == 0.0 && u->heater_duty_b == 0.0);
    }
    if (!n->drive_enable) {
        CHECK(u->motor_voltage_V == 0.0);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1) {
        return 0;
    }
    static hil_node_t node;
    const hil_node_cfg_t cfg = {.mode = (data[0] & 1u) ? HIL_NODE_REALTIME : HIL_NODE_LOCKSTEP,
                                .lost_after_misses = 1u + ((data[0] >> 1) & 7u),
                                .lost_after_us = (data[0] & 0x10u) ? 20000u : 0u};
    CHECK(hil_node_init(&node, &cfg) == 0);
    uint8_t alive[3] = {0, 0, 0};
    uint32_t now_us = 0u;
    for (size_t off = 1; off + 12 <= size; off += 12) {
        const uint8_t *r = data + off;
        const size_t which = r[0];
        const uint32_t id = which < 3 ? IDS[which] : 0x7FFu - (uint32_t)(which & 0x3Fu);
        const size_t dlc = (r[1] & 0x80u) ? (size_t)(r[1] & 0x0Fu) : 8u;
        uint8_t frame[16] = {0};
        memcpy(frame, r + 2, 8);
        if (which < 3 && (r[10] & 2u)) {
            const int delta = (int)(int8_t)r[11] / 16;
            set_tick(id, frame, hil_node_wire_tick(node.tick + (uint32_t)delta));
        }
        if (which < 3 && (r[10] & 1u)) {
            rig_e2e_protect(id, frame, &alive[which]);
        }
        now_us += 50u * r[11];
        const uint64_t before = node.cnt.rx_frames;
        const int rc = hil_node_on_frame(&node, id, frame, dlc, now_us);
        CHECK(rc == HIL_NODE_OK || rc == HIL_NODE_REJ_DLC || rc == HIL_NODE_REJ_UNKNOWN ||
              rc == HIL_NODE_REJ_CRC || rc == HIL_NODE_REJ_REPEAT || rc == HIL_NODE_REJ_RANGE ||
              rc == HIL_NODE_REJ_PAST || rc == HIL_NODE_REJ_FUTURE);
        CHECK(node.cnt.rx_frames == before + 1u);
        const hil_node_counters_t *c = &node.cnt;
        CHECK(c->rx_frames ==
              c->accepted_motor + c->accepted_heater + c->accepted_status + hil_node_rejected(c));
        if (r[10] & 4u) {
            plant_actuators_t u;
            (void)hil_node_end_tick(&node, now_us, &u);
            check_actuators(&node, &u);
        }
    }
    return 0;
}
