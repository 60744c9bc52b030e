/* rig_proto - see rig_proto.h. Thin layer over the cantools-generated codec (rigcan.h). */
#include "rig_proto.h"

#include <math.h>

#include "rig_bounds.h"
#include "rigcan.h"

_Static_assert(RIG_ID_HOST_ESTOP == RIGCAN_HOST_ESTOP_FRAME_ID, "DBC ID");
_Static_assert(RIG_ID_CTRL_STATUS == RIGCAN_CTRL_STATUS_FRAME_ID, "DBC ID");
_Static_assert(RIG_ID_PLANT_STATUS == RIGCAN_PLANT_STATUS_FRAME_ID, "DBC ID");
_Static_assert(RIG_ID_HOST_HEARTBEAT == RIGCAN_HOST_HEARTBEAT_FRAME_ID, "DBC ID");
_Static_assert(RIG_ID_CTRL_MOTOR == RIGCAN_CTRL_MOTOR_FRAME_ID, "DBC ID");
_Static_assert(RIG_ID_CTRL_HEATER == RIGCAN_CTRL_HEATER_FRAME_ID, "DBC ID");
_Static_assert(RIG_ID_PLANT_ENC_PROBE == RIGCAN_PLANT_ENC_PROBE_FRAME_ID, "DBC ID");
_Static_assert(RIG_ID_PLANT_ACCEL == RIGCAN_PLANT_ACCEL_FRAME_ID, "DBC ID");
_Static_assert(RIG_ID_PLANT_THERMO == RIGCAN_PLANT_THERMO_FRAME_ID, "DBC ID");
_Static_assert(RIG_ID_HOST_CMD == RIGCAN_HOST_CMD_FRAME_ID, "DBC ID");
_Static_assert(RIG_ID_HOST_SETPOINT == RIGCAN_HOST_SETPOINT_FRAME_ID, "DBC ID");
_Static_assert(RIG_ID_HOST_SCHED_ENTRY == RIGCAN_HOST_SCHED_ENTRY_FRAME_ID, "DBC ID");
_Static_assert(RIG_ID_HOST_SCHED_COMMIT == RIGCAN_HOST_SCHED_COMMIT_FRAME_ID, "DBC ID");
_Static_assert(RIG_ID_CTRL_TELEM_SCHED == RIGCAN_CTRL_TELEM_SCHED_FRAME_ID, "DBC ID");
_Static_assert(RIG_ID_CTRL_TELEM_SPEED == RIGCAN_CTRL_TELEM_SPEED_FRAME_ID, "DBC ID");
_Static_assert(RIG_ID_CTRL_TELEM_CHAMBER == RIGCAN_CTRL_TELEM_CHAMBER_FRAME_ID, "DBC ID");
_Static_assert(RIG_ID_CTRL_TELEM_VIB == RIGCAN_CTRL_TELEM_VIB_FRAME_ID, "DBC ID");
_Static_assert(RIG_ID_CTRL_TELEM_TIMING == RIGCAN_CTRL_TELEM_TIMING_FRAME_ID, "DBC ID");
_Static_assert(RIG_ID_CTRL_TELEM_RXERR == RIGCAN_CTRL_TELEM_RXERR_FRAME_ID, "DBC ID");

static uint8_t clamp_u8(uint8_t v, uint8_t lo, uint8_t hi)
{
    return v < lo ? lo : (v > hi ? hi : v);
}

#define DEG_PER_RAD 57.29577951f
#define M_PER_UM    1.0e-6f

/* Bounds, clamping and the exact decoder come from the DBC (rig_bounds.h). */
#define ENC(msg, sig, v)       rigcan_##msg##_##sig##_encode(rig_##msg##_##sig##_clamp(v))
#define DEC(msg, sig, raw)     rig_##msg##_##sig##_decode(raw)
#define INRANGE(msg, sig, raw) rigcan_##msg##_##sig##_is_in_range(raw)
#define FINISH(msg, id)                                                                            \
    do {                                                                                           \
        (void)rigcan_##msg##_pack(out, &s, 8u);                                                    \
        rig_e2e_protect((id), out, alive);                                                         \
    } while (0)
#define START_UNPACK(msg)                                                                          \
    struct rigcan_##msg##_t s;                                                                     \
    if (in == NULL || m == NULL || rigcan_##msg##_unpack(&s, in, 8u) != 0) {                       \
        return RIG_PROTO_ERR_ARG;                                                                  \
    }

void rig_pack_estop(const rig_estop_t *m, uint8_t *alive, uint8_t out[8])
{
    struct rigcan_host_estop_t s = {0};
    s.e_stop = m->estop ? 1u : 0u;
    FINISH(host_estop, RIG_ID_HOST_ESTOP);
}

int rig_unpack_estop(const uint8_t in[8], rig_estop_t *m)
{
    START_UNPACK(host_estop);
    m->estop = s.e_stop != 0u;
    return 0;
}

void rig_pack_host_heartbeat(const rig_host_heartbeat_t *m, uint8_t *alive, uint8_t out[8])
{
    struct rigcan_host_heartbeat_t s = {0};
    s.session = m->session;
    FINISH(host_heartbeat, RIG_ID_HOST_HEARTBEAT);
}

int rig_unpack_host_heartbeat(const uint8_t in[8], rig_host_heartbeat_t *m)
{
    START_UNPACK(host_heartbeat);
    if (!INRANGE(host_heartbeat, session, s.session)) {
        return RIG_PROTO_ERR_RANGE;
    }
    m->session = s.session;
    return 0;
}

void rig_pack_ctrl_status(const rig_ctrl_status_t *m, uint8_t *alive, uint8_t out[8])
{
    struct rigcan_ctrl_status_t s = {0};
    s.state = (uint8_t)(m->state & 0x0Fu);
    s.faults = m->faults;
    s.uptime = m->uptime_s;
    FINISH(ctrl_status, RIG_ID_CTRL_STATUS);
}

int rig_unpack_ctrl_status(const uint8_t in[8], rig_ctrl_status_t *m)
{
    START_UNPACK(ctrl_status);
    if (!INRANGE(ctrl_status, state, s.state)) {
        return RIG_PROTO_ERR_RANGE;
    }
    m->state = s.state;
    m->faults = s.faults;
    m->uptime_s = s.uptime;
    return 0;
}

void rig_pack_plant_status(const rig_plant_status_t *m, uint8_t *alive, uint8_t out[8])
{
    struct rigcan_plant_status_t s = {0};
    s.contact = m->contact ? 1u : 0u;
    s.tick = m->tick;
    s.rx_err_dlc = m->rx_dlc;
    s.rx_err_crc = m->rx_crc;
    s.rx_err_seq = m->rx_seq;
    s.rx_err_other = m->rx_other;
    FINISH(plant_status, RIG_ID_PLANT_STATUS);
}

int rig_unpack_plant_status(const uint8_t in[8], rig_plant_status_t *m)
{
    START_UNPACK(plant_status);
    m->contact = s.contact != 0u;
    m->tick = s.tick;
    m->rx_dlc = s.rx_err_dlc;
    m->rx_crc = s.rx_err_crc;
    m->rx_seq = s.rx_err_seq;
    m->rx_other = s.rx_err_other;
    return 0;
}

void rig_pack_motor(const rig_motor_t *m, uint8_t *alive, uint8_t out[8])
{
    struct rigcan_ctrl_motor_t s = {0};
    s.drive_enable = m->drive_enable ? 1u : 0u;
    s.tick = m->tick;
    s.motor_voltage = ENC(ctrl_motor, motor_voltage, m->motor_voltage_V);
    FINISH(ctrl_motor, RIG_ID_CTRL_MOTOR);
}

int rig_unpack_motor(const uint8_t in[8], rig_motor_t *m)
{
    START_UNPACK(ctrl_motor);
    if (!INRANGE(ctrl_motor, motor_voltage, s.motor_voltage)) {
        return RIG_PROTO_ERR_RANGE;
    }
    m->drive_enable = s.drive_enable != 0u;
    m->tick = s.tick;
    m->motor_voltage_V = DEC(ctrl_motor, motor_voltage, s.motor_voltage);
    return 0;
}

void rig_pack_heater(const rig_heater_t *m, uint8_t *alive, uint8_t out[8])
{
    struct rigcan_ctrl_heater_t s = {0};
    s.tick = m->tick;
    s.power_enable_a = m->power_enable_a ? 1u : 0u;
    s.power_enable_b = m->power_enable_b ? 1u : 0u;
    s.duty_a = ENC(ctrl_heater, duty_a, 100.0f * m->duty_a);
    s.duty_b = ENC(ctrl_heater, duty_b, 100.0f * m->duty_b);
    FINISH(ctrl_heater, RIG_ID_CTRL_HEATER);
}

int rig_unpack_heater(const uint8_t in[8], rig_heater_t *m)
{
    START_UNPACK(ctrl_heater);
    if (!INRANGE(ctrl_heater, duty_a, s.duty_a) || !INRANGE(ctrl_heater, duty_b, s.duty_b)) {
        return RIG_PROTO_ERR_RANGE;
    }
    m->tick = s.tick;
    m->power_enable_a = s.power_enable_a != 0u;
    m->power_enable_b = s.power_enable_b != 0u;
    m->duty_a = DEC(ctrl_heater, duty_a, s.duty_a) / 100.0f;
    m->duty_b = DEC(ctrl_heater, duty_b, s.duty_b) / 100.0f;
    return 0;
}

void rig_pack_enc_probe(const rig_enc_probe_t *m, uint8_t *alive, uint8_t out[8])
{
    struct rigcan_plant_enc_probe_t s = {0};
    s.encoder_count = (uint16_t)(m->encoder_low & RIG_ENC_WIRE_MASK);
    s.tick = m->tick;
    s.probe_x = ENC(plant_enc_probe, probe_x, m->probe_x_m / M_PER_UM);
    s.probe_y = ENC(plant_enc_probe, probe_y, m->probe_y_m / M_PER_UM);
    FINISH(plant_enc_probe, RIG_ID_PLANT_ENC_PROBE);
}

int rig_unpack_enc_probe(const uint8_t in[8], rig_enc_probe_t *m)
{
    START_UNPACK(plant_enc_probe);
    m->encoder_low = s.encoder_count;
    m->tick = s.tick;
    m->probe_x_m = M_PER_UM * DEC(plant_enc_probe, probe_x, s.probe_x);
    m->probe_y_m = M_PER_UM * DEC(plant_enc_probe, probe_y, s.probe_y);
    return 0;
}

void rig_pack_accel(const rig_accel_t *m, uint8_t *alive, uint8_t out[8])
{
    struct rigcan_plant_accel_t s = {0};
    s.tick = (uint8_t)(m->tick & 0xFFu); /* the wire keeps the low 8 bits */
    s.accel_x = ENC(plant_accel, accel_x, m->accel_x_m_s2);
    s.accel_y = ENC(plant_accel, accel_y, m->accel_y_m_s2);
    s.motor_current = ENC(plant_accel, motor_current, m->motor_current_A);
    FINISH(plant_accel, RIG_ID_PLANT_ACCEL);
}

int rig_unpack_accel(const uint8_t in[8], rig_accel_t *m)
{
    START_UNPACK(plant_accel);
    m->tick = s.tick;
    m->accel_x_m_s2 = DEC(plant_accel, accel_x, s.accel_x);
    m->accel_y_m_s2 = DEC(plant_accel, accel_y, s.accel_y);
    m->motor_current_A = DEC(plant_accel, motor_current, s.motor_current);
    return 0;
}

void rig_pack_thermo(const rig_thermo_t *m, uint8_t *alive, uint8_t out[8])
{
    struct rigcan_plant_thermo_t s = {0};
    s.tc_fault_a = m->tc_fault_a ? 1u : 0u;
    s.tc_fault_b = m->tc_fault_b ? 1u : 0u;
    s.tick = m->tick;
    s.temp_a = ENC(plant_thermo, temp_a, m->temp_a_degc);
    s.temp_b = ENC(plant_thermo, temp_b, m->temp_b_degc);
    FINISH(plant_thermo, RIG_ID_PLANT_THERMO);
}

int rig_unpack_thermo(const uint8_t in[8], rig_thermo_t *m)
{
    START_UNPACK(plant_thermo);
    m->tc_fault_a = s.tc_fault_a != 0u;
    m->tc_fault_b = s.tc_fault_b != 0u;
    m->tick = s.tick;
    m->temp_a_degc = DEC(plant_thermo, temp_a, s.temp_a);
    m->temp_b_degc = DEC(plant_thermo, temp_b, s.temp_b);
    return 0;
}

void rig_pack_host_cmd(const rig_host_cmd_t *m, uint8_t *alive, uint8_t out[8])
{
    struct rigcan_host_cmd_t s = {0};
    s.request = (uint8_t)(m->request & 0x0Fu);
    s.target_speed = ENC(host_cmd, target_speed, m->target_speed_hz);
    s.ramp_rate = ENC(host_cmd, ramp_rate, m->ramp_rate_hz_s);
    FINISH(host_cmd, RIG_ID_HOST_CMD);
}

int rig_unpack_host_cmd(const uint8_t in[8], rig_host_cmd_t *m)
{
    START_UNPACK(host_cmd);
    if (!INRANGE(host_cmd, request, s.request) ||
        !INRANGE(host_cmd, target_speed, s.target_speed) ||
        !INRANGE(host_cmd, ramp_rate, s.ramp_rate)) {
        return RIG_PROTO_ERR_RANGE;
    }
    m->request = s.request;
    m->target_speed_hz = DEC(host_cmd, target_speed, s.target_speed);
    m->ramp_rate_hz_s = DEC(host_cmd, ramp_rate, s.ramp_rate);
    return 0;
}

void rig_pack_setpoint(const rig_setpoint_t *m, uint8_t *alive, uint8_t out[8])
{
    struct rigcan_host_setpoint_t s = {0};
    s.enable_a = m->enable_a ? 1u : 0u;
    s.enable_b = m->enable_b ? 1u : 0u;
    s.tref_a = ENC(host_setpoint, tref_a, m->tref_a_degc);
    s.tref_b = ENC(host_setpoint, tref_b, m->tref_b_degc);
    FINISH(host_setpoint, RIG_ID_HOST_SETPOINT);
}

int rig_unpack_setpoint(const uint8_t in[8], rig_setpoint_t *m)
{
    START_UNPACK(host_setpoint);
    if (!INRANGE(host_setpoint, tref_a, s.tref_a) || !INRANGE(host_setpoint, tref_b, s.tref_b)) {
        return RIG_PROTO_ERR_RANGE;
    }
    m->enable_a = s.enable_a != 0u;
    m->enable_b = s.enable_b != 0u;
    m->tref_a_degc = DEC(host_setpoint, tref_a, s.tref_a);
    m->tref_b_degc = DEC(host_setpoint, tref_b, s.tref_b);
    return 0;
}

void rig_pack_sched_entry(const rig_sched_entry_t *m, uint8_t *alive, uint8_t out[8])
{
    struct rigcan_host_sched_entry_t s = {0};
    s.table = (uint8_t)(m->table & 0x01u);
    s.index = (uint8_t)(m->index & 0x0Fu);
    s.count = clamp_u8(m->count, RIG_HOST_SCHED_ENTRY_COUNT_MIN, RIG_HOST_SCHED_ENTRY_COUNT_MAX);
    s.speed_hz = ENC(host_sched_entry, speed_hz, m->speed_hz);
    s.setpoint_degc = ENC(host_sched_entry, setpoint_degc, m->setpoint_degc);
    FINISH(host_sched_entry, RIG_ID_HOST_SCHED_ENTRY);
}

int rig_unpack_sched_entry(const uint8_t in[8], rig_sched_entry_t *m)
{
    START_UNPACK(host_sched_entry);
    if (!INRANGE(host_sched_entry, count, s.count) ||
        !INRANGE(host_sched_entry, speed_hz, s.speed_hz) ||
        !INRANGE(host_sched_entry, setpoint_degc, s.setpoint_degc)) {
        return RIG_PROTO_ERR_RANGE;
    }
    m->table = s.table;
    m->index = s.index;
    m->count = s.count;
    m->speed_hz = DEC(host_sched_entry, speed_hz, s.speed_hz);
    m->setpoint_degc = DEC(host_sched_entry, setpoint_degc, s.setpoint_degc);
    return 0;
}

void rig_pack_sched_commit(const rig_sched_commit_t *m, uint8_t *alive, uint8_t out[8])
{
    struct rigcan_host_sched_commit_t s = {0};
    s.op = (uint8_t)(m->op & 0x03u);
    s.table = (uint8_t)(m->table & 0x01u);
    s.follow_a = m->follow_a ? 1u : 0u;
    s.follow_b = m->follow_b ? 1u : 0u;
    s.count = clamp_u8(m->count, RIG_HOST_SCHED_COMMIT_COUNT_MIN, RIG_HOST_SCHED_COMMIT_COUNT_MAX);
    s.checksum = m->checksum;
    FINISH(host_sched_commit, RIG_ID_HOST_SCHED_COMMIT);
}

int rig_unpack_sched_commit(const uint8_t in[8], rig_sched_commit_t *m)
{
    START_UNPACK(host_sched_commit);
    if (!INRANGE(host_sched_commit, count, s.count)) {
        return RIG_PROTO_ERR_RANGE;
    }
    m->op = s.op;
    m->table = s.table;
    m->follow_a = s.follow_a != 0u;
    m->follow_b = s.follow_b != 0u;
    m->count = s.count;
    m->checksum = s.checksum;
    return 0;
}

void rig_pack_telem_sched(const rig_telem_sched_t *m, uint8_t *alive, uint8_t out[8])
{
    struct rigcan_ctrl_telem_sched_t s = {0};
    s.on = m->on ? 1u : 0u;
    s.active_table = (uint8_t)(m->active_table & 0x01u);
    s.ramp_valid = m->ramp_valid ? 1u : 0u;
    s.steady_valid = m->steady_valid ? 1u : 0u;
    s.rejected = m->rejected ? 1u : 0u;
    s.follow_a = m->follow_a ? 1u : 0u;
    s.follow_b = m->follow_b ? 1u : 0u;
    s.last_error = (uint8_t)(m->last_error & 0x0Fu);
    s.index = (uint8_t)(m->index & 0x0Fu);
    s.reject_count = m->reject_count;
    s.entry_errors = m->entry_errors;
    s.setpoint = ENC(ctrl_telem_sched, setpoint, m->setpoint_degc);
    FINISH(ctrl_telem_sched, RIG_ID_CTRL_TELEM_SCHED);
}

int rig_unpack_telem_sched(const uint8_t in[8], rig_telem_sched_t *m)
{
    START_UNPACK(ctrl_telem_sched);
    m->on = s.on != 0u;
    m->active_table = s.active_table;
    m->ramp_valid = s.ramp_valid != 0u;
    m->steady_valid = s.steady_valid != 0u;
    m->rejected = s.rejected != 0u;
    m->follow_a = s.follow_a != 0u;
    m->follow_b = s.follow_b != 0u;
    m->last_error = s.last_error;
    m->index = s.index;
    m->reject_count = s.reject_count;
    m->entry_errors = s.entry_errors;
    m->setpoint_degc = DEC(ctrl_telem_sched, setpoint, s.setpoint);
    return 0;
}

void rig_pack_telem_speed(const rig_telem_speed_t *m, uint8_t *alive, uint8_t out[8])
{
    struct rigcan_ctrl_telem_speed_t s = {0};
    s.state = (uint8_t)(m->state & 0x0Fu);
    s.speed_est = ENC(ctrl_telem_speed, speed_est, m->speed_est_hz);
    s.speed_ref = ENC(ctrl_telem_speed, speed_ref, m->speed_ref_hz);
    s.motor_voltage = ENC(ctrl_telem_speed, motor_voltage, m->motor_voltage_V);
    FINISH(ctrl_telem_speed, RIG_ID_CTRL_TELEM_SPEED);
}

int rig_unpack_telem_speed(const uint8_t in[8], rig_telem_speed_t *m)
{
    START_UNPACK(ctrl_telem_speed);
    if (!INRANGE(ctrl_telem_speed, motor_voltage, s.motor_voltage)) {
        return RIG_PROTO_ERR_RANGE;
    }
    m->state = s.state;
    m->speed_est_hz = DEC(ctrl_telem_speed, speed_est, s.speed_est);
    m->speed_ref_hz = DEC(ctrl_telem_speed, speed_ref, s.speed_ref);
    m->motor_voltage_V = DEC(ctrl_telem_speed, motor_voltage, s.motor_voltage);
    return 0;
}

void rig_pack_telem_chamber(const rig_telem_chamber_t *m, uint8_t *alive, uint8_t out[8])
{
    struct rigcan_ctrl_telem_chamber_t s = {0};
    s.tref_a = ENC(ctrl_telem_chamber, tref_a, m->tref_a_degc);
    s.tref_b = ENC(ctrl_telem_chamber, tref_b, m->tref_b_degc);
    s.duty_a = ENC(ctrl_telem_chamber, duty_a, 100.0f * m->duty_a);
    s.duty_b = ENC(ctrl_telem_chamber, duty_b, 100.0f * m->duty_b);
    FINISH(ctrl_telem_chamber, RIG_ID_CTRL_TELEM_CHAMBER);
}

int rig_unpack_telem_chamber(const uint8_t in[8], rig_telem_chamber_t *m)
{
    START_UNPACK(ctrl_telem_chamber);
    if (!INRANGE(ctrl_telem_chamber, duty_a, s.duty_a) ||
        !INRANGE(ctrl_telem_chamber, duty_b, s.duty_b)) {
        return RIG_PROTO_ERR_RANGE;
    }
    m->tref_a_degc = DEC(ctrl_telem_chamber, tref_a, s.tref_a);
    m->tref_b_degc = DEC(ctrl_telem_chamber, tref_b, s.tref_b);
    m->duty_a = DEC(ctrl_telem_chamber, duty_a, s.duty_a) / 100.0f;
    m->duty_b = DEC(ctrl_telem_chamber, duty_b, s.duty_b) / 100.0f;
    return 0;
}

void rig_pack_telem_vib(const rig_telem_vib_t *m, uint8_t *alive, uint8_t out[8])
{
    struct rigcan_ctrl_telem_vib_t s = {0};
    s.amp_alpha = ENC(ctrl_telem_vib, amp_alpha, DEG_PER_RAD * m->amp_alpha_rad);
    s.amp_beta = ENC(ctrl_telem_vib, amp_beta, DEG_PER_RAD * m->amp_beta_rad);
    s.rev_count = m->revs;
    FINISH(ctrl_telem_vib, RIG_ID_CTRL_TELEM_VIB);
}

int rig_unpack_telem_vib(const uint8_t in[8], rig_telem_vib_t *m)
{
    START_UNPACK(ctrl_telem_vib);
    m->amp_alpha_rad = DEC(ctrl_telem_vib, amp_alpha, s.amp_alpha) / DEG_PER_RAD;
    m->amp_beta_rad = DEC(ctrl_telem_vib, amp_beta, s.amp_beta) / DEG_PER_RAD;
    m->revs = s.rev_count;
    return 0;
}

void rig_pack_telem_timing(const rig_telem_timing_t *m, uint8_t *alive, uint8_t out[8])
{
    struct rigcan_ctrl_telem_timing_t s = {0};
    s.overruns = m->overruns;
    s.jitter_max = m->jitter_max_us;
    s.rxq_drops = m->rxq_drops;
    FINISH(ctrl_telem_timing, RIG_ID_CTRL_TELEM_TIMING);
}

int rig_unpack_telem_timing(const uint8_t in[8], rig_telem_timing_t *m)
{
    START_UNPACK(ctrl_telem_timing);
    m->overruns = s.overruns;
    m->jitter_max_us = s.jitter_max;
    m->rxq_drops = s.rxq_drops;
    return 0;
}

void rig_pack_telem_rxerr(const rig_telem_rxerr_t *m, uint8_t *alive, uint8_t out[8])
{
    struct rigcan_ctrl_telem_rxerr_t s = {0};
    s.rx_err_dlc = m->dlc;
    s.rx_err_crc = m->crc;
    s.rx_err_repeat = m->repeat;
    s.rx_err_skip = m->skip;
    s.rx_err_unknown = m->unknown;
    s.rx_err_stale = m->stale;
    FINISH(ctrl_telem_rxerr, RIG_ID_CTRL_TELEM_RXERR);
}

int rig_unpack_telem_rxerr(const uint8_t in[8], rig_telem_rxerr_t *m)
{
    START_UNPACK(ctrl_telem_rxerr);
    m->dlc = s.rx_err_dlc;
    m->crc = s.rx_err_crc;
    m->repeat = s.rx_err_repeat;
    m->skip = s.rx_err_skip;
    m->unknown = s.rx_err_unknown;
    m->stale = s.rx_err_stale;
    return 0;
}
