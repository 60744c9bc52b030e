/*
 * ds_board - the rig controller on a DS1103-like board (ds_hal.h): the 1 kHz interrupt task.
 *
 * Two variants share the timing, watchdog and telemetry code:
 *   - ds_board_tick(): local I/O. The board reads the sensors itself (encoder counter, ADC,
 *     e-stop and thermocouple-fault inputs), calls ctrl_step() and drives the actuators (DAC
 *     to the motor amplifier, heater PWM, drive-enable output). Host commands come from the
 *     host-command mailbox below.
 *   - ds_board_can_tick(): the board is the controller node on the rig's CAN bus. It drains
 *     the CAN receive mailbox into rig_node_rx(), adds the hard-wired e-stop input, and calls
 *     rig_node_step(), which sends the actuator and telemetry frames (rig_node.h). Host
 *     commands come over CAN (HOST_CMD frames).
 * The port's timer interrupt handler calls one of them for its single ds_board_t.
 *
 * Timing (both variants): at entry the cycle timer gives the time since the previous entry,
 * which is the dt handed to the controller (the nominal 1 ms for the first tick). An entry
 * more than 1.5 periods after the previous one counts the periods that were missed as
 * overruns; a task whose own execution takes longer than one period counts one more. The
 * execution time (last, maximum) and the worst lateness go into the telemetry block, and in
 * the CAN variant into CTRL_TELEM_TIMING (rig_node_set_timing: overruns, lateness, frames
 * the CAN controller dropped). The watchdog is kicked at the end of every completed task.
 *
 * Host-command mailbox: a ControlDesk-like tool writes it in the board's dual-port memory
 * whenever it likes, while the task runs. Write protocol (host): seq_begin = s, then the
 * fields, then seq_end = s, with s the previous sequence number + 1 (never 0). The task
 * applies a command when seq_begin == seq_end != the last applied one (read before and after
 * the fields, so a write in progress is never half-applied: it is counted in cmd_torn and
 * taken on a later tick), counts sequence numbers it never saw in cmd_missed (the host wrote
 * faster than 1 kHz), and acknowledges in the telemetry block: cmd_ack_seq = s, cmd_ack_status
 * = 0 (accepted) or -EINVAL (refused by the controller: see ctrl.h). request CTRL_REQ_NONE
 * carries only set-points.
 *
 * Telemetry block: written by the task every tick, read by the host at any time: seq is odd
 * while the task writes, even when the block is consistent (read seq, the fields, seq again;
 * use the copy when both are equal and even).
 */
#ifndef DS_BOARD_H
#define DS_BOARD_H

#include <stdbool.h>
#include <stdint.h>

#include "ctrl.h"
#include "ds_hal.h"
#include "rig_node.h"

/** Sensor and actuator scaling of the board's wiring. */
typedef struct {
    float probe_m_per_V;     /**< [m/V] eddy-current probe gain */
    float accel_m_s2_per_V;  /**< [(m/s^2)/V] accelerometer gain */
    float tc_degc_per_V;     /**< [degC/V] thermocouple amplifier gain */
    float tc_offset_degc;    /**< [degC] thermocouple amplifier output at 0 V */
    float motor_V_per_dac_V; /**< [V/V] power amplifier gain (motor volts per DAC volt) */
    uint32_t tc_every_ticks; /**< [ticks] thermocouple sample period (10: 100 Hz) */
    uint32_t period_us;      /**< [us] timer period (1000) */
} ds_board_cfg_t;

/** Host -> board command mailbox (dual-port memory). */
typedef struct {
    volatile uint32_t seq_begin;   /**< [-] written first */
    volatile uint8_t request;      /**< [-] CTRL_REQ_* (NONE: set-points only) */
    volatile float target_hz;      /**< [Hz] for RUN / SET_SPEED */
    volatile float ramp_hz_s;      /**< [Hz/s] for RUN / SET_SPEED */
    volatile uint8_t has_setpoint; /**< [-] 1: apply sp_enable / sp_tref_degc */
    volatile uint8_t sp_enable[CTRL_N_CHAMBERS];
    volatile float sp_tref_degc[CTRL_N_CHAMBERS]; /**< [degC] chamber set-points */
    volatile uint32_t seq_end;                    /**< [-] written last */
} ds_mailbox_t;

/** Board -> host telemetry block (dual-port memory). */
typedef struct {
    volatile uint32_t seq;                       /**< [-] odd while being written */
    volatile uint32_t ticks;                     /**< [ticks] completed tasks */
    volatile uint8_t state;                      /**< [-] CTRL_STATE_* */
    volatile uint32_t faults;                    /**< [-] sticky fault bits CTRL_F_* */
    volatile uint32_t warnings;                  /**< [-] sticky warning bits */
    volatile float speed_hz;                     /**< [Hz] estimated speed */
    volatile float vib_alpha_rad;                /**< [rad] per-revolution amplitude, tilt alpha */
    volatile float vib_beta_rad;                 /**< [rad] tilt beta */
    volatile float motor_voltage_V;              /**< [V] motor voltage commanded */
    volatile float heater_duty[CTRL_N_CHAMBERS]; /**< [-] */
    volatile uint32_t exec_us;                   /**< [us] execution time of the last task */
    volatile uint32_t exec_max_us;               /**< [us] longest execution time */
    volatile uint32_t late_max_us;               /**< [us] latest entry after its nominal time */
    volatile uint32_t overruns;                  /**< [periods] missed or overrun periods (grows) */
    volatile uint32_t cmd_ack_seq;               /**< [-] mailbox sequence number last applied */
    volatile int32_t cmd_ack_status;             /**< [-] 0 accepted, -EINVAL refused */
    volatile uint32_t cmd_torn;   /**< [-] ticks that saw a mailbox write in progress */
    volatile uint32_t cmd_missed; /**< [-] sequence numbers never seen (grows) */
    volatile uint32_t adc_errors; /**< [-] failed ADC conversions (grows) */
} ds_telemetry_t;

typedef struct {
    ds_board_cfg_t cfg;
    ctrl_t ctrl;     /**< local-I/O variant */
    rig_node_t node; /**< CAN variant */
    ctrl_inputs_t in;
    ctrl_outputs_t out;
    ds_mailbox_t mailbox; /**< host writes */
    ds_telemetry_t telem; /**< host reads */
    bool can_variant;
    bool started; /**< a tick ran (last_entry is valid) */
    bool enc_have;
    uint32_t enc_raw;    /**< [counts] last encoder counter value */
    uint32_t enc32;      /**< [counts] extended count */
    uint32_t last_entry; /**< [cycles] cycle timer at the previous entry */
    uint32_t cycles_per_us;
    uint32_t now_us;     /**< [us] board clock (sum of the measured periods, wraps) */
    uint32_t rem_cycles; /**< cycles not yet counted in now_us */
    uint32_t tc_phase;   /**< ticks since the last thermocouple sample */
    uint32_t last_seq;   /**< mailbox sequence number last applied (0: none) */
} ds_board_t;

/** The board's wiring as the rig has it (gains in firmware/PORTING.md). */
void ds_board_cfg_default(ds_board_cfg_t *cfg);

/**
 * Initialise for one variant (cal NULL: ctrl_calib_default). Sets every output to safe
 * (0 V, drive off, heaters 0) and then starts the 1 kHz timer.
 * @return 0, or a negative errno-style code (-EINVAL: bad configuration or calibration;
 * the timer's code if it failed to start).
 */
int ds_board_init(ds_board_t *b, const ds_board_cfg_t *cfg, const ctrl_calib_t *cal,
                  bool can_variant);

/** The 1 kHz timer interrupt, local-I/O variant. */
void ds_board_tick(ds_board_t *b);

/** The 1 kHz timer interrupt, CAN variant. */
void ds_board_can_tick(ds_board_t *b);

#endif /* DS_BOARD_H */
