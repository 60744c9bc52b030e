/* hil_node - protocol logic of the HIL plant node. Contract in node.h. */
#include "node.h"

#include <math.h>
#include <string.h>

#include "rig_bounds.h" /* the DBC's ranges and exact decoders (generated) */
#include "rig_enums.h"
#include "rigcan.h"

/* Receive table: order gives the channel index returned by rig_e2e_rx_accept. */
enum { RX_MOTOR = 0, RX_HEATER = 1, RX_STATUS = 2, RX_N = 3 };
static const rig_e2e_rx_spec_t rx_spec[RX_N] = {
    {RIGCAN_CTRL_MOTOR_FRAME_ID, HIL_NODE_MOTOR_STALE_us},
    {RIGCAN_CTRL_HEATER_FRAME_ID, HIL_NODE_HEATER_STALE_us},
    {RIGCAN_CTRL_STATUS_FRAME_ID, HIL_NODE_STATUS_STALE_us},
};

enum { TX_THERMO = 0, TX_STATUS = 1, TX_ACCEL = 2, TX_ENC = 3 };

int hil_node_init(hil_node_t *node, const hil_node_cfg_t *cfg)
{
    if (node == NULL || cfg == NULL || cfg->lost_after_misses < 1u ||
        (cfg->mode != HIL_NODE_LOCKSTEP && cfg->mode != HIL_NODE_REALTIME)) {
        return HIL_NODE_EINVAL;
    }
    memset(node, 0, sizeof *node);
    node->cfg = *cfg;
    node->last_motor_tick = -1;
    node->last_heater_tick = -1;
    if (rig_e2e_rx_init(&node->rx, rx_spec, RX_N) != 0) {
        return HIL_NODE_EINVAL;
    }
    return HIL_NODE_OK;
}

uint64_t hil_node_rejected(const hil_node_counters_t *cnt)
{
    return cnt->rej_dlc + cnt->rej_crc + cnt->rej_repeat + cnt->rej_unknown + cnt->rej_range +
           cnt->rej_past + cnt->rej_future;
}

/* Age of a command tick relative to the current tick: > 0 past, 0 now, < 0 future. */
static int32_t tick_age(const hil_node_t *node, uint16_t wire_tick)
{
    return (int32_t)(int16_t)(uint16_t)(hil_node_wire_tick(node->tick) - wire_tick);
}

/* Tick acceptance for a command of one kind; last is the last accepted wire tick (-1). */
static int check_tick(hil_node_t *node, uint16_t wire_tick, int32_t last)
{
    int32_t age = tick_age(node, wire_tick);
    if (age < 0) {
        node->cnt.rej_future++;
        return HIL_NODE_REJ_FUTURE;
    }
    if (node->cfg.mode == HIL_NODE_LOCKSTEP) {
        if (age != 0) {
            node->cnt.rej_past++;
            return HIL_NODE_REJ_PAST;
        }
        return HIL_NODE_OK;
    }
    if (age > HIL_NODE_REALTIME_AGE) {
        node->cnt.rej_past++;
        return HIL_NODE_REJ_PAST;
    }
    if (last >= 0) {
        /* Older than the last accepted one: a replay or a reordered frame. */
        int32_t rel = (int32_t)(int16_t)(uint16_t)(wire_tick - (uint16_t)last);
        if (rel < 0) {
            node->cnt.rej_past++;
            return HIL_NODE_REJ_PAST;
        }
    }
    return HIL_NODE_OK;
}

static int on_motor(hil_node_t *node, const uint8_t *data, uint32_t now_us)
{
    struct rigcan_ctrl_motor_t m;
    if (rigcan_ctrl_motor_unpack(&m, data, 8u) != 0) {
        node->cnt.rej_range++;
        return HIL_NODE_REJ_RANGE;
    }
    double volts = (double)rig_ctrl_motor_motor_voltage_decode(m.motor_voltage);
    if (!isfinite(volts) || fabs(volts) > HIL_NODE_V_MAX_V || m.drive_enable > 1u) {
        node->cnt.rej_range++;
        return HIL_NODE_REJ_RANGE;
    }
    int rc = check_tick(node, m.tick, node->last_motor_tick);
    if (rc != HIL_NODE_OK) {
        return rc;
    }
    node->drive_enable = m.drive_enable != 0u;
    node->cmd.motor_voltage_V = node->drive_enable ? volts : 0.0;
    node->last_motor_tick = m.tick;
    node->last_motor_us = now_us;
    node->motor_this_tick = true;
    node->heard_controller = true;
    node->cnt.accepted_motor++;
    return HIL_NODE_OK;
}

static int on_heater(hil_node_t *node, const uint8_t *data)
{
    struct rigcan_ctrl_heater_t h;
    if (rigcan_ctrl_heater_unpack(&h, data, 8u) != 0) {
        node->cnt.rej_range++;
        return HIL_NODE_REJ_RANGE;
    }
    double a = (double)rig_ctrl_heater_duty_a_decode(h.duty_a);
    double b = (double)rig_ctrl_heater_duty_b_decode(h.duty_b);
    const double lo = (double)RIG_CTRL_HEATER_DUTY_A_MIN, hi = (double)RIG_CTRL_HEATER_DUTY_A_MAX;
    if (!(a >= lo && a <= hi && b >= lo && b <= hi)) {
        node->cnt.rej_range++;
        return HIL_NODE_REJ_RANGE;
    }
    int rc = check_tick(node, h.tick, node->last_heater_tick);
    if (rc != HIL_NODE_OK) {
        return rc;
    }
    node->cmd.heater_duty_a = a / 100.0;
    node->cmd.heater_duty_b = b / 100.0;
    node->heater_power[0] = h.power_enable_a != 0u; /* power only when enabled */
    node->heater_power[1] = h.power_enable_b != 0u;
    node->last_heater_tick = h.tick;
    node->cnt.accepted_heater++;
    return HIL_NODE_OK;
}

static int on_status(hil_node_t *node, const uint8_t *data)
{
    struct rigcan_ctrl_status_t s;
    if (rigcan_ctrl_status_unpack(&s, data, 8u) != 0 || s.state >= RIG_N_CTRL_STATE) {
        node->cnt.rej_range++;
        return HIL_NODE_REJ_RANGE;
    }
    node->ctrl_state = s.state;
    node->ctrl_faults = s.faults;
    node->cnt.accepted_status++;
    return HIL_NODE_OK;
}

int hil_node_on_frame(hil_node_t *node, uint32_t can_id, const uint8_t *data, size_t dlc,
                      uint32_t now_us)
{
    if (node == NULL || (data == NULL && dlc > 0u)) {
        return HIL_NODE_EINVAL;
    }
    static const uint8_t empty[8] = {0};
    node->cnt.rx_frames++;
    uint32_t skipped_before = node->rx.cnt.skipped;
    int ch = rig_e2e_rx_accept(&node->rx, can_id, data != NULL ? data : empty, dlc, now_us);
    switch (ch) {
    case RIG_E2E_ERR_DLC:
        node->cnt.rej_dlc++;
        return HIL_NODE_REJ_DLC;
    case RIG_E2E_ERR_UNKNOWN:
        node->cnt.rej_unknown++;
        return HIL_NODE_REJ_UNKNOWN;
    case RIG_E2E_ERR_CRC:
        node->cnt.rej_crc++;
        return HIL_NODE_REJ_CRC;
    case RIG_E2E_ERR_REPEAT:
        node->cnt.rej_repeat++;
        return HIL_NODE_REJ_REPEAT;
    default:
        break;
    }
    if (ch < 0) {
        return HIL_NODE_EINVAL;
    }
    if (node->rx.cnt.skipped != skipped_before) {
        node->cnt.seq_skipped++;
    }
    switch (ch) {
    case RX_MOTOR:
        return on_motor(node, data, now_us);
    case RX_HEATER:
        return on_heater(node, data);
    default:
        return on_status(node, data);
    }
}

bool hil_node_end_tick(hil_node_t *node, uint32_t now_us, plant_actuators_t *u)
{
    bool miss = false;
    (void)rig_e2e_rx_poll(&node->rx, now_us);
    if (node->motor_this_tick) {
        node->consecutive_miss = 0;
        node->lost = false;
    } else if (node->heard_controller) {
        miss = true;
        node->cnt.misses++;
        if (node->consecutive_miss < UINT32_MAX) {
            node->consecutive_miss++;
        }
        const bool too_long = node->cfg.lost_after_us > 0u &&
                              (uint32_t)(now_us - node->last_motor_us) >= node->cfg.lost_after_us;
        if (!node->lost && (node->consecutive_miss >= node->cfg.lost_after_misses || too_long)) {
            node->lost = true;
            node->cnt.lost_events++;
        }
    }
    if (node->lost || !node->heard_controller) {
        /* Safe state: bridge off, heaters off; the held command is forgotten too, so a
         * returning controller starts from its own first command. */
        node->cmd.motor_voltage_V = 0.0;
        node->cmd.heater_duty_a = 0.0;
        node->cmd.heater_duty_b = 0.0;
        node->heater_power[0] = false;
        node->heater_power[1] = false;
        node->drive_enable = false;
        if (node->lost) {
            node->cnt.safe_ticks++;
        }
    }
    *u = node->cmd;
    node->motor_this_tick = false;
    node->tick++;
    return miss;
}

static double clampd(double v, double lo, double hi)
{
    if (!(v >= lo)) { /* also catches NaN */
        return lo;
    }
    return v > hi ? hi : v;
}

static void protect(hil_node_t *node, hil_node_frame_t *f, int which)
{
    rig_e2e_protect(f->can_id, f->data, &node->tx_alive[which]);
}

static uint8_t sat8(uint64_t v)
{
    return v > 255u ? (uint8_t)255u : (uint8_t)v;
}

size_t hil_node_tx_frames(hil_node_t *node, const plant_sensors_t *y, bool contact,
                          hil_node_frame_t *out, size_t cap)
{
    size_t n = 0;
    uint16_t tick = hil_node_wire_tick(node->tick - node->clock_lag);
    if (node->tick % 10u == 0u && n < cap) {
        struct rigcan_plant_thermo_t t;
        memset(&t, 0, sizeof t);
        t.tick = tick;
        t.tc_fault_a = isfinite(y->tc_a_degc) ? 0u : 1u;
        t.tc_fault_b = isfinite(y->tc_b_degc) ? 0u : 1u;
        double ta = clampd(y->tc_a_degc, (double)RIG_PLANT_THERMO_TEMP_A_MIN,
                           (double)RIG_PLANT_THERMO_TEMP_A_MAX);
        double tb = clampd(y->tc_b_degc, (double)RIG_PLANT_THERMO_TEMP_B_MIN,
                           (double)RIG_PLANT_THERMO_TEMP_B_MAX);
        t.temp_a = rigcan_plant_thermo_temp_a_encode((float)ta);
        t.temp_b = rigcan_plant_thermo_temp_b_encode((float)tb);
        out[n].can_id = RIGCAN_PLANT_THERMO_FRAME_ID;
        (void)rigcan_plant_thermo_pack(out[n].data, &t, 8u);
        protect(node, &out[n], TX_THERMO);
        n++;
    }
    if (node->tick % 10u == 5u && n < cap) {
        struct rigcan_plant_status_t s;
        memset(&s, 0, sizeof s);
        s.tick = tick;
        s.contact = contact ? 1u : 0u;
        s.rx_err_dlc = sat8(node->cnt.rej_dlc);
        s.rx_err_crc = sat8(node->cnt.rej_crc);
        s.rx_err_seq = sat8(node->cnt.rej_repeat + node->cnt.seq_skipped);
        s.rx_err_other = sat8(node->cnt.rej_unknown + node->cnt.rej_range + node->cnt.rej_past +
                              node->cnt.rej_future);
        out[n].can_id = RIGCAN_PLANT_STATUS_FRAME_ID;
        (void)rigcan_plant_status_pack(out[n].data, &s, 8u);
        protect(node, &out[n], TX_STATUS);
        n++;
    }
    if (n < cap) {
        struct rigcan_plant_accel_t a;
        memset(&a, 0, sizeof a);
        a.tick = (uint8_t)(tick & 0xFFu); /* low 8 bits: matched with PLANT_ENC_PROBE's tick */
        a.accel_x = rigcan_plant_accel_accel_x_encode(
            (float)clampd(y->accel_x_m_s2, (double)RIG_PLANT_ACCEL_ACCEL_X_MIN,
                          (double)RIG_PLANT_ACCEL_ACCEL_X_MAX));
        a.accel_y = rigcan_plant_accel_accel_y_encode(
            (float)clampd(y->accel_y_m_s2, (double)RIG_PLANT_ACCEL_ACCEL_Y_MIN,
                          (double)RIG_PLANT_ACCEL_ACCEL_Y_MAX));
        a.motor_current = rigcan_plant_accel_motor_current_encode(
            (float)clampd(y->motor_current_A, (double)RIG_PLANT_ACCEL_MOTOR_CURRENT_MIN,
                          (double)RIG_PLANT_ACCEL_MOTOR_CURRENT_MAX));
        out[n].can_id = RIGCAN_PLANT_ACCEL_FRAME_ID;
        (void)rigcan_plant_accel_pack(out[n].data, &a, 8u);
        protect(node, &out[n], TX_ACCEL);
        n++;
    }
    if (n < cap) {
        struct rigcan_plant_enc_probe_t e;
        memset(&e, 0, sizeof e);
        e.tick = tick;
        e.encoder_count = (uint16_t)(y->encoder_count & 0x0FFFu);
        e.probe_x = rigcan_plant_enc_probe_probe_x_encode(
            (float)clampd(y->probe_x_m * 1e6, (double)RIG_PLANT_ENC_PROBE_PROBE_X_MIN,
                          (double)RIG_PLANT_ENC_PROBE_PROBE_X_MAX));
        e.probe_y = rigcan_plant_enc_probe_probe_y_encode(
            (float)clampd(y->probe_y_m * 1e6, (double)RIG_PLANT_ENC_PROBE_PROBE_Y_MIN,
                          (double)RIG_PLANT_ENC_PROBE_PROBE_Y_MAX));
        out[n].can_id = RIGCAN_PLANT_ENC_PROBE_FRAME_ID;
        (void)rigcan_plant_enc_probe_pack(out[n].data, &e, 8u);
        protect(node, &out[n], TX_ENC);
        n++;
    }
    return n;
}
