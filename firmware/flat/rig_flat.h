/*
 * rig_flat - the controller as one step function of plain arrays, for model-based users:
 * a Simulink Legacy Code Tool block or a hand-written C S-function (firmware/PORTING.md has
 * the LCT definition), or any caller that wants scalars and arrays instead of C structs.
 *
 *   rig_flat_init(state, params, params_u32)            once (Simulink: Start)
 *   rig_flat_step(state, encoder_count, sensors, flags, command, schedule,
 *                 params, params_u32, dt_s, out, status) every period (Simulink: Outputs)
 *
 * state is caller-owned memory of RIG_FLAT_STATE_WORDS 32-bit words, 8-byte aligned (a
 * Simulink DWork vector is); it holds the whole controller (ctrl_t) and never moves. Every
 * array has the fixed length of its RIG_FLAT_N_* macro; the index of each element is its
 * RIG_FLAT_<ARRAY>_<NAME> enumerator below. No allocation, no clock, float32 only, the same
 * ctrl_step as every other board: rig_flat adds only the translation.
 *
 * Inputs that are events in the core (a host command, a set-point, a schedule transfer) are
 * levels here, with a sequence number beside them: the event happens in the step in which
 * the sequence number differs from the previous step's (any change; 0 at init means "none
 * yet"). So a held RUN or CLEAR_FAULTS is applied once, and a new clear needs a new number.
 *
 * Calibration: params / params_u32 (the ctrl_calib_t fields of RIG_FLAT_PARAM_* /
 * RIG_FLAT_PARAMU_*; rig_flat_param_name() gives each its name with unit) may change between
 * any two steps. A changed set is checked as a whole (ctrl_calib_check): valid, it applies
 * from this step on; invalid, the previous one stays, status[RIG_FLAT_STATUS_PARAM_REJECTED]
 * grows and status[RIG_FLAT_STATUS_PARAM_OK] is 0 until a valid set arrives. NULL: unchanged.
 * Fields of ctrl_calib_t without an index keep their ctrl_calib_default() value.
 *
 * Set-point schedule: schedule[] holds both tables (ramp and steady, up to 16 entries of
 * speed [Hz] and set-point [degC] each, entry 0 at 0 Hz, speeds increasing; tsched.h). On a
 * new SCHED_SEQ the controller's tables are cleared, the tables with a non-zero count are
 * transferred and checked exactly as over CAN (at the wire's resolution, 1 mHz and 0.01 degC,
 * with the CRC computed here), and scheduling is turned on when SCHED_ON is 1 (and at least
 * one FOLLOW is 1), off otherwise. status[RIG_FLAT_STATUS_SCHED_ERROR] holds the TSCHED_E_* code
 * of the last transfer's first failure (a refused table, a refused ON), 0 when all of it went
 * through. A new SP_SEQ (a host set-point) turns the schedule off, as in ctrl.h.
 *
 * Outputs: out[] (floats) and status[] (integers: state, the 32-bit fault word, counters).
 * No NaN ever reaches out[] (the core holds its outputs on a bad input, ctrl.h). A state that
 * was never initialised (or is misaligned) gives zero actuator outputs and status STATE =
 * RIG_FLAT_NOT_INITIALISED.
 */
#ifndef RIG_FLAT_H
#define RIG_FLAT_H

#include <stddef.h>
#include <stdint.h>

#include "ctrl.h"

#define RIG_FLAT_STATE_WORDS     640u /**< [32-bit words] caller-owned state, 8-byte aligned */
#define RIG_FLAT_NOT_INITIALISED 255u /**< status[STATE] before a good rig_flat_init */
#define RIG_FLAT_SCHED_ENTRIES   TSCHED_MAX_ENTRIES

/** sensors[]: what the board measured this period. */
enum {
    RIG_FLAT_SENSOR_PROBE_X_M,    /**< [m] probe displacement X */
    RIG_FLAT_SENSOR_PROBE_Y_M,    /**< [m] probe displacement Y */
    RIG_FLAT_SENSOR_ACCEL_X_M_S2, /**< [m/s^2] housing acceleration X (plausibility checked) */
    RIG_FLAT_SENSOR_ACCEL_Y_M_S2, /**< [m/s^2] */
    RIG_FLAT_SENSOR_TC_A_DEGC,    /**< [degC] thermocouple chamber A */
    RIG_FLAT_SENSOR_TC_B_DEGC,    /**< [degC] thermocouple chamber B */
    RIG_FLAT_N_SENSORS
};

/** flags[]: 0 or 1. */
enum {
    RIG_FLAT_FLAG_ENC_NEW,       /**< encoder and probes sampled this period */
    RIG_FLAT_FLAG_ACCEL_NEW,     /**< accelerometers sampled this period */
    RIG_FLAT_FLAG_TC_NEW,        /**< a thermocouple sample this period (100 Hz on the rig) */
    RIG_FLAT_FLAG_TC_BAD_A,      /**< thermocouple amplifier A reports a fault */
    RIG_FLAT_FLAG_TC_BAD_B,      /**< thermocouple amplifier B reports a fault */
    RIG_FLAT_FLAG_ESTOP,         /**< e-stop asserted (level) */
    RIG_FLAT_FLAG_SENSORS_FRESH, /**< the 1 kHz sensors are alive */
    RIG_FLAT_FLAG_THERMO_FRESH,  /**< the thermocouples are alive */
    RIG_FLAT_FLAG_PLANT_ALIVE,   /**< the plant's heartbeat is alive (1 with local I/O) */
    RIG_FLAT_FLAG_CONTACT,       /**< the plant reports rotor-bearing contact */
    RIG_FLAT_N_FLAGS
};

/** command[]: host command and chamber set-points. */
enum {
    RIG_FLAT_CMD_SEQ,            /**< [-] a change applies REQUEST/TARGET/RAMP once */
    RIG_FLAT_CMD_REQUEST,        /**< [-] CTRL_REQ_* */
    RIG_FLAT_CMD_TARGET_HZ,      /**< [Hz] for RUN / SET_SPEED */
    RIG_FLAT_CMD_RAMP_HZ_S,      /**< [Hz/s] for RUN / SET_SPEED */
    RIG_FLAT_CMD_SP_SEQ,         /**< [-] a change applies the set-points once */
    RIG_FLAT_CMD_SP_ENABLE_A,    /**< [-] 0/1 chamber A loop on */
    RIG_FLAT_CMD_SP_ENABLE_B,    /**< [-] 0/1 */
    RIG_FLAT_CMD_SP_TREF_A_DEGC, /**< [degC] chamber A set-point */
    RIG_FLAT_CMD_SP_TREF_B_DEGC, /**< [degC] */
    RIG_FLAT_N_COMMAND
};

/** schedule[]: the set-point schedule (tsched.h). */
enum {
    RIG_FLAT_SCHED_SEQ,          /**< [-] a change transfers the tables and sets ON/OFF */
    RIG_FLAT_SCHED_ON,           /**< [-] 0/1 */
    RIG_FLAT_SCHED_FOLLOW_A,     /**< [-] 0/1 chamber A follows */
    RIG_FLAT_SCHED_FOLLOW_B,     /**< [-] 0/1 */
    RIG_FLAT_SCHED_RAMP_COUNT,   /**< [-] entries of the ramp table, 0..16 (0: none) */
    RIG_FLAT_SCHED_STEADY_COUNT, /**< [-] entries of the steady table, 0..16 */
    RIG_FLAT_SCHED_RAMP_HZ,      /**< [Hz] 16 entry speeds of the ramp table */
    RIG_FLAT_SCHED_RAMP_DEGC = RIG_FLAT_SCHED_RAMP_HZ + RIG_FLAT_SCHED_ENTRIES,   /**< [degC] 16 */
    RIG_FLAT_SCHED_STEADY_HZ = RIG_FLAT_SCHED_RAMP_DEGC + RIG_FLAT_SCHED_ENTRIES, /**< [Hz] */
    RIG_FLAT_SCHED_STEADY_DEGC = RIG_FLAT_SCHED_STEADY_HZ + RIG_FLAT_SCHED_ENTRIES, /**< [degC] */
    RIG_FLAT_N_SCHEDULE = RIG_FLAT_SCHED_STEADY_DEGC + RIG_FLAT_SCHED_ENTRIES
};

/** out[]: actuator commands and estimates. */
enum {
    RIG_FLAT_OUT_MOTOR_V,             /**< [V] motor voltage (0 when the drive is off) */
    RIG_FLAT_OUT_DRIVE_ENABLE,        /**< [-] 0/1 */
    RIG_FLAT_OUT_HEATER_A,            /**< [-] duty 0..1 */
    RIG_FLAT_OUT_HEATER_B,            /**< [-] */
    RIG_FLAT_OUT_SPEED_EST_HZ,        /**< [Hz] estimated shaft speed */
    RIG_FLAT_OUT_TARGET_HZ,           /**< [Hz] commanded target speed */
    RIG_FLAT_OUT_VIB_ALPHA_RAD,       /**< [rad] per-revolution vibration amplitude, tilt alpha */
    RIG_FLAT_OUT_VIB_BETA_RAD,        /**< [rad] tilt beta */
    RIG_FLAT_OUT_TSET_A_DEGC,         /**< [degC] chamber A set-point in use */
    RIG_FLAT_OUT_TSET_B_DEGC,         /**< [degC] */
    RIG_FLAT_OUT_SCHED_SETPOINT_DEGC, /**< [degC] the schedule's set-point now */
    RIG_FLAT_N_OUT
};

/** status[]: integers. */
enum {
    RIG_FLAT_STATUS_STATE,          /**< [-] CTRL_STATE_* (or RIG_FLAT_NOT_INITIALISED) */
    RIG_FLAT_STATUS_FAULTS,         /**< [-] sticky fault bits CTRL_F_* (32 bits) */
    RIG_FLAT_STATUS_WARNINGS,       /**< [-] sticky unmasked causes */
    RIG_FLAT_STATUS_CAUSES,         /**< [-] fault causes present this step */
    RIG_FLAT_STATUS_CMD_REJECTED,   /**< [-] commands and set-points refused (grows) */
    RIG_FLAT_STATUS_PARAM_OK,       /**< [-] 1: the last calibration given was valid */
    RIG_FLAT_STATUS_PARAM_REJECTED, /**< [-] calibrations refused (grows) */
    RIG_FLAT_STATUS_SCHED_ON,       /**< [-] 0/1 set-points follow the schedule */
    RIG_FLAT_STATUS_SCHED_ERROR,    /**< [-] TSCHED_E_* of the last transfer's first failure */
    RIG_FLAT_STATUS_STEPS,          /**< [-] accepted steps (grows) */
    RIG_FLAT_N_STATUS
};

/** params[]: the float fields of ctrl_calib_t (names with units: rig_flat_param_name). */
enum {
    RIG_FLAT_PARAM_EST_COUNTS_PER_REV,
    RIG_FLAT_PARAM_EST_POLE_RAD_S,
    RIG_FLAT_PARAM_EST_RESYNC_COUNTS,
    RIG_FLAT_PARAM_VIB_PROBE_HEIGHT_M,
    RIG_FLAT_PARAM_VIB_COUNTS_PER_REV,
    RIG_FLAT_PARAM_VIB_WINDOW_TIMEOUT_S,
    RIG_FLAT_PARAM_CH_KP_W_K,
    RIG_FLAT_PARAM_CH_KI_W_K_S,
    RIG_FLAT_PARAM_CH_HEATER_MAX_W,
    RIG_FLAT_PARAM_CH_MODEL_C_J_K,
    RIG_FLAT_PARAM_CH_MODEL_G_W_K,
    RIG_FLAT_PARAM_CH_AMBIENT_DEGC,
    RIG_FLAT_PARAM_CH_REF_TAU_S,
    RIG_FLAT_PARAM_CH_REF_RATE_UP,
    RIG_FLAT_PARAM_CH_REF_RATE_DN,
    RIG_FLAT_PARAM_CH_MEAS_LAG_S,
    RIG_FLAT_PARAM_CH_FAST_TAU_S,
    RIG_FLAT_PARAM_CH_FAST_HEADROOM_UP,
    RIG_FLAT_PARAM_CH_FAST_HEADROOM_DN,
    RIG_FLAT_PARAM_CH_TREF_MIN_DEGC,
    RIG_FLAT_PARAM_CH_TREF_MAX_DEGC,
    RIG_FLAT_PARAM_CH_TC_MIN_DEGC,
    RIG_FLAT_PARAM_CH_TC_MAX_DEGC,
    RIG_FLAT_PARAM_CH_TC_FROZEN_S,
    RIG_FLAT_PARAM_SPEED_KP_V_HZ,
    RIG_FLAT_PARAM_SPEED_KI_V_HZ_S,
    RIG_FLAT_PARAM_V_MAX_V,
    RIG_FLAT_PARAM_MOTOR_R_OHM,
    RIG_FLAT_PARAM_MOTOR_KT_N_M_A,
    RIG_FLAT_PARAM_MOTOR_KE_V_S_RAD,
    RIG_FLAT_PARAM_MOTOR_J_KG_M2,
    RIG_FLAT_PARAM_MOTOR_B_N_M_S,
    RIG_FLAT_PARAM_MOTOR_TC_N_M,
    RIG_FLAT_PARAM_MOTOR_W0_RAD_S,
    RIG_FLAT_PARAM_MAX_TARGET_HZ,
    RIG_FLAT_PARAM_MAX_RAMP_HZ_S,
    RIG_FLAT_PARAM_STOP_RATE_HZ_S,
    RIG_FLAT_PARAM_STOPPED_HZ,
    RIG_FLAT_PARAM_OVERSPEED_HZ,
    RIG_FLAT_PARAM_OVERTEMP_DEGC,
    RIG_FLAT_PARAM_VIB_LIMIT_RAD,
    RIG_FLAT_PARAM_CAN_ERR_LIMIT,
    RIG_FLAT_PARAM_CAN_ERR_LEAK_1_S,
    RIG_FLAT_PARAM_BOOT_MIN_S,
    RIG_FLAT_PARAM_SCHED_SPEED_MAX_HZ,
    RIG_FLAT_PARAM_SCHED_HYST_HZ,
    RIG_FLAT_N_PARAMS
};

/** params_u32[]: the integer fields of ctrl_calib_t. */
enum {
    RIG_FLAT_PARAMU_CH_TC_BAD_LIMIT, /**< [samples] */
    RIG_FLAT_PARAMU_NONFINITE_LIMIT, /**< [steps] */
    RIG_FLAT_PARAMU_FAULT_MASK,      /**< [-] CTRL_F_* bits that force FAULT */
    RIG_FLAT_N_PARAMS_U32
};

/** The rig's calibration (ctrl_calib_default) as the two parameter arrays. */
void rig_flat_default_params(float params[RIG_FLAT_N_PARAMS],
                             uint32_t params_u32[RIG_FLAT_N_PARAMS_U32]);

/** "ctrl_calib_t field [unit]" of params[i] (i < RIG_FLAT_N_PARAMS), of params_u32[i -
 * RIG_FLAT_N_PARAMS] above that, NULL past the end. */
const char *rig_flat_param_name(size_t i);

/** Initialise the state (params NULL: the defaults). @return 0, or -EINVAL (state NULL or
 * not 8-byte aligned, or an invalid calibration: the state then runs on the defaults). */
int rig_flat_init(uint32_t state[RIG_FLAT_STATE_WORDS], const float params[RIG_FLAT_N_PARAMS],
                  const uint32_t params_u32[RIG_FLAT_N_PARAMS_U32]);

/** One control period of dt_s [s]. See the file comment. */
void rig_flat_step(uint32_t state[RIG_FLAT_STATE_WORDS], uint32_t encoder_count,
                   const float sensors[RIG_FLAT_N_SENSORS], const uint8_t flags[RIG_FLAT_N_FLAGS],
                   const float command[RIG_FLAT_N_COMMAND],
                   const float schedule[RIG_FLAT_N_SCHEDULE], const float params[RIG_FLAT_N_PARAMS],
                   const uint32_t params_u32[RIG_FLAT_N_PARAMS_U32], float dt_s,
                   float out[RIG_FLAT_N_OUT], uint32_t status[RIG_FLAT_N_STATUS]);

#endif /* RIG_FLAT_H */
