/*
 * rig_proto - the frames of firmware/rig.dbc as C structs in physical units, float32.
 *
 * pack:   fills 8 bytes from a struct with the generated codec (rigcan.h), clamping every
 *         value to its DBC range first (a non-finite value becomes 0 before clamping, so a
 *         NaN motor voltage goes out as 0 V), then applies E2E protection (rig_e2e_protect)
 *         with the caller's per-ID alive counter. Infallible.
 *         The ranges are the DBC's (rig_bounds.h, generated: RIG_<MSG>_<SIG>_MIN/_MAX).
 * unpack: decodes 8 bytes that rig_e2e_rx_accept already validated, with the exact decoder
 *         of rig_bounds.h (raw / (1/scale)): a raw value becomes the float nearest its decimal
 *         value, so full scale decodes to exactly the DBC bound (raw 24000 -> 24.0f V, where
 *         raw * 0.001f would give 24.0000019 and fail a receiver's |V| <= 24). Returns 0, or
 *         RIG_PROTO_ERR_RANGE when a raw value lies outside its DBC range (the struct is then
 *         left unchanged; count it as a bad frame), or RIG_PROTO_ERR_ARG on a NULL pointer.
 *
 * Units are SI unless the name says otherwise; duties are fractions 0..1 here (percent on the
 * wire); probe displacements are metres here (micrometres on the wire).
 */
#ifndef RIG_PROTO_H
#define RIG_PROTO_H

#include <stdbool.h>
#include <stdint.h>

#include "rig_e2e.h"
#include "rig_enums.h" /* the DBC value tables: CTRL_STATE_*, CTRL_REQ_*, CTRL_F_* ... */

#ifdef __cplusplus
extern "C" {
#endif

#define RIG_PROTO_ERR_RANGE (-20) /**< a decoded raw value is outside its DBC range */
#define RIG_PROTO_ERR_ARG   (-21) /**< NULL pointer */

/* CAN IDs (the same values as RIGCAN_*_FRAME_ID; checked at compile time in rig_proto.c). */
#define RIG_ID_HOST_ESTOP         0x010u
#define RIG_ID_CTRL_STATUS        0x020u
#define RIG_ID_PLANT_STATUS       0x030u
#define RIG_ID_HOST_HEARTBEAT     0x040u
#define RIG_ID_CTRL_MOTOR         0x100u
#define RIG_ID_CTRL_HEATER        0x108u
#define RIG_ID_PLANT_ENC_PROBE    0x110u
#define RIG_ID_PLANT_ACCEL        0x111u
#define RIG_ID_PLANT_THERMO       0x118u
#define RIG_ID_HOST_CMD           0x200u
#define RIG_ID_HOST_SETPOINT      0x201u
#define RIG_ID_HOST_SCHED_ENTRY   0x202u
#define RIG_ID_HOST_SCHED_COMMIT  0x203u
#define RIG_ID_CTRL_TELEM_SPEED   0x300u
#define RIG_ID_CTRL_TELEM_CHAMBER 0x301u
#define RIG_ID_CTRL_TELEM_VIB     0x302u
#define RIG_ID_CTRL_TELEM_TIMING  0x303u
#define RIG_ID_CTRL_TELEM_RXERR   0x304u
#define RIG_ID_CTRL_TELEM_SCHED   0x305u

/** Encoder counts carried on the wire (low bits of the 32-bit count). */
#define RIG_ENC_WIRE_BITS 12u
#define RIG_ENC_WIRE_MASK 0x0FFFu

typedef struct {
    bool estop; /**< [-] 1 = emergency stop requested */
} rig_estop_t;

typedef struct {
    uint32_t session; /**< [-] nonzero, drawn by the host at its start */
} rig_host_heartbeat_t;

typedef struct {
    uint8_t state;     /**< [-] supervisor state, CTRL_STATE_* (0..5) */
    uint32_t faults;   /**< [-] sticky fault bits, CTRL_F_* */
    uint16_t uptime_s; /**< [s] controller uptime, wraps after 65536 s */
} rig_ctrl_status_t;

typedef struct {
    bool contact;     /**< [-] rotor-bearing contact in the last 10 ms */
    uint16_t tick;    /**< [ms] plant tick, low 16 bits */
    uint8_t rx_dlc;   /**< [-] plant rx counters, saturating */
    uint8_t rx_crc;   /**< [-] */
    uint8_t rx_seq;   /**< [-] */
    uint8_t rx_other; /**< [-] */
} rig_plant_status_t;

typedef struct {
    bool drive_enable;     /**< [-] 0 = bridge off */
    uint16_t tick;         /**< [ms] tick answered */
    float motor_voltage_V; /**< [V] -24..24 */
} rig_motor_t;

typedef struct {
    uint16_t tick;       /**< [ms] tick answered */
    float duty_a;        /**< [-] 0..1 */
    float duty_b;        /**< [-] 0..1 */
    bool power_enable_a; /**< [-] heater A supply on (false cuts it whatever the duty) */
    bool power_enable_b; /**< [-] heater B supply on */
} rig_heater_t;

typedef struct {
    uint16_t encoder_low; /**< [counts] low 12 bits of the 32-bit count (rig_enc_extend) */
    uint16_t tick;        /**< [ms] plant tick, low 16 bits */
    float probe_x_m;      /**< [m] -1.024e-3 .. 1.0235e-3, 0.5 um steps */
    float probe_y_m;      /**< [m] */
} rig_enc_probe_t;

typedef struct {
    uint16_t tick;         /**< [ms] plant tick; the wire carries its low 8 bits */
    float accel_x_m_s2;    /**< [m/s^2] -512..511.98, 1/64 steps */
    float accel_y_m_s2;    /**< [m/s^2] */
    float motor_current_A; /**< [A] -4.096..4.094, 2 mA steps */
} rig_accel_t;

typedef struct {
    bool tc_fault_a;   /**< [-] */
    bool tc_fault_b;   /**< [-] */
    uint16_t tick;     /**< [ms] */
    float temp_a_degc; /**< [degC] -100..555.35, 0.01 steps */
    float temp_b_degc; /**< [degC] */
} rig_thermo_t;

typedef struct {
    uint8_t request;       /**< [-] CTRL_REQ_* */
    float target_speed_hz; /**< [Hz] 0..RIG_HOST_CMD_TARGET_SPEED_MAX */
    float ramp_rate_hz_s;  /**< [Hz/s] 0..10 */
} rig_host_cmd_t;

typedef struct {
    bool enable_a;     /**< [-] */
    bool enable_b;     /**< [-] */
    float tref_a_degc; /**< [degC] 20..85 */
    float tref_b_degc; /**< [degC] 20..85 */
} rig_setpoint_t;

/** One entry of a chamber set-point schedule table (HOST_SCHED_ENTRY). */
typedef struct {
    uint8_t table;       /**< [-] 0 ramp, 1 steady */
    uint8_t index;       /**< [-] 0..15 */
    uint8_t count;       /**< [-] entries in the table, 1..16 */
    float speed_hz;      /**< [Hz] 0..50, 0.001 steps */
    float setpoint_degc; /**< [degC] 20..100, 0.01 steps */
} rig_sched_entry_t;

/** Schedule control (HOST_SCHED_COMMIT). */
typedef struct {
    uint8_t op;        /**< [-] 0 COMMIT, 1 ON, 2 OFF, 3 CLEAR */
    uint8_t table;     /**< [-] COMMIT: 0 ramp, 1 steady */
    bool follow_a;     /**< [-] ON: chamber A follows */
    bool follow_b;     /**< [-] ON: chamber B follows */
    uint8_t count;     /**< [-] COMMIT: entries sent, 0..16 */
    uint16_t checksum; /**< [-] COMMIT: CRC-16/CCITT-FALSE of the table (tsched.h) */
} rig_sched_commit_t;

/** Schedule status (CTRL_TELEM_SCHED). */
typedef struct {
    bool on;              /**< [-] set-points follow the schedule */
    uint8_t active_table; /**< [-] 0 ramp, 1 steady */
    bool ramp_valid;      /**< [-] */
    bool steady_valid;    /**< [-] */
    bool rejected;        /**< [-] status bit: last transfer rejected */
    bool follow_a;        /**< [-] */
    bool follow_b;        /**< [-] */
    uint8_t last_error;   /**< [-] TSCHED_E_* */
    uint8_t index;        /**< [-] entry in use */
    uint8_t reject_count; /**< [-] saturating */
    uint8_t entry_errors; /**< [-] saturating */
    float setpoint_degc;  /**< [degC] 0..655.35 */
} rig_telem_sched_t;

typedef struct {
    uint8_t state;         /**< [-] */
    float speed_est_hz;    /**< [Hz] */
    float speed_ref_hz;    /**< [Hz] */
    float motor_voltage_V; /**< [V] */
} rig_telem_speed_t;

typedef struct {
    float tref_a_degc; /**< [degC] 0..163.83 */
    float tref_b_degc; /**< [degC] */
    float duty_a;      /**< [-] 0..1 */
    float duty_b;      /**< [-] 0..1 */
} rig_telem_chamber_t;

typedef struct {
    float amp_alpha_rad; /**< [rad] per-revolution amplitude (deg on the wire, 0..6.5535) */
    float amp_beta_rad;  /**< [rad] */
    uint16_t revs;       /**< [rev] wraps */
} rig_telem_vib_t;

typedef struct {
    uint16_t overruns;      /**< [-] saturating */
    uint16_t jitter_max_us; /**< [us] saturating */
    uint16_t rxq_drops;     /**< [-] saturating */
} rig_telem_timing_t;

typedef struct {
    uint8_t dlc, crc, repeat, skip, unknown, stale; /**< [-] saturating copies */
} rig_telem_rxerr_t;

void rig_pack_estop(const rig_estop_t *m, uint8_t *alive, uint8_t out[8]);
void rig_pack_host_heartbeat(const rig_host_heartbeat_t *m, uint8_t *alive, uint8_t out[8]);
void rig_pack_ctrl_status(const rig_ctrl_status_t *m, uint8_t *alive, uint8_t out[8]);
void rig_pack_plant_status(const rig_plant_status_t *m, uint8_t *alive, uint8_t out[8]);
void rig_pack_motor(const rig_motor_t *m, uint8_t *alive, uint8_t out[8]);
void rig_pack_heater(const rig_heater_t *m, uint8_t *alive, uint8_t out[8]);
void rig_pack_enc_probe(const rig_enc_probe_t *m, uint8_t *alive, uint8_t out[8]);
void rig_pack_accel(const rig_accel_t *m, uint8_t *alive, uint8_t out[8]);
void rig_pack_thermo(const rig_thermo_t *m, uint8_t *alive, uint8_t out[8]);
void rig_pack_host_cmd(const rig_host_cmd_t *m, uint8_t *alive, uint8_t out[8]);
void rig_pack_setpoint(const rig_setpoint_t *m, uint8_t *alive, uint8_t out[8]);
void rig_pack_sched_entry(const rig_sched_entry_t *m, uint8_t *alive, uint8_t out[8]);
void rig_pack_sched_commit(const rig_sched_commit_t *m, uint8_t *alive, uint8_t out[8]);
void rig_pack_telem_sched(const rig_telem_sched_t *m, uint8_t *alive, uint8_t out[8]);
void rig_pack_telem_speed(const rig_telem_speed_t *m, uint8_t *alive, uint8_t out[8]);
void rig_pack_telem_chamber(const rig_telem_chamber_t *m, uint8_t *alive, uint8_t out[8]);
void rig_pack_telem_vib(const rig_telem_vib_t *m, uint8_t *alive, uint8_t out[8]);
void rig_pack_telem_timing(const rig_telem_timing_t *m, uint8_t *alive, uint8_t out[8]);
void rig_pack_telem_rxerr(const rig_telem_rxerr_t *m, uint8_t *alive, uint8_t out[8]);

int rig_unpack_estop(const uint8_t in[8], rig_estop_t *m);
int rig_unpack_host_heartbeat(const uint8_t in[8], rig_host_heartbeat_t *m);
int rig_unpack_ctrl_status(const uint8_t in[8], rig_ctrl_status_t *m);
int rig_unpack_plant_status(const uint8_t in[8], rig_plant_status_t *m);
int rig_unpack_motor(const uint8_t in[8], rig_motor_t *m);
int rig_unpack_heater(const uint8_t in[8], rig_heater_t *m);
int rig_unpack_enc_probe(const uint8_t in[8], rig_enc_probe_t *m);
int rig_unpack_accel(const uint8_t in[8], rig_accel_t *m);
int rig_unpack_thermo(const uint8_t in[8], rig_thermo_t *m);
int rig_unpack_host_cmd(const uint8_t in[8], rig_host_cmd_t *m);
int rig_unpack_setpoint(const uint8_t in[8], rig_setpoint_t *m);
int rig_unpack_sched_entry(const uint8_t in[8], rig_sched_entry_t *m);
int rig_unpack_sched_commit(const uint8_t in[8], rig_sched_commit_t *m);
int rig_unpack_telem_sched(const uint8_t in[8], rig_telem_sched_t *m);
int rig_unpack_telem_speed(const uint8_t in[8], rig_telem_speed_t *m);
int rig_unpack_telem_chamber(const uint8_t in[8], rig_telem_chamber_t *m);
int rig_unpack_telem_vib(const uint8_t in[8], rig_telem_vib_t *m);
int rig_unpack_telem_timing(const uint8_t in[8], rig_telem_timing_t *m);
int rig_unpack_telem_rxerr(const uint8_t in[8], rig_telem_rxerr_t *m);

/**
 * Extend the 12-bit wire count to the 32-bit count: the result is the 32-bit value nearest to
 * prev whose low 12 bits equal low. Correct while the count moved by less than 2048 between
 * the two frames (< 1 rev per ms at 2000 counts/rev).
 */
static inline uint32_t rig_enc_extend(uint32_t prev, uint16_t low)
{
    uint32_t d = ((uint32_t)low - prev) & RIG_ENC_WIRE_MASK;
    if (d >= (RIG_ENC_WIRE_MASK + 1u) / 2u) {
        d -= RIG_ENC_WIRE_MASK + 1u; /* modulo 2^32: a negative step */
    }
    return prev + d;
}

/** Signed difference a - b of two 16-bit ticks (wrap-aware). */
static inline int32_t rig_tick_diff(uint16_t a, uint16_t b)
{
    return (int32_t)(int16_t)(uint16_t)(a - b);
}

#ifdef __cplusplus
}
#endif
#endif /* RIG_PROTO_H */
