/*
 * ctrl - the rig controller core: one pure step function of (state, inputs, dt).
 *
 *   ctrl_step(&ctrl, &inputs, dt_s, &outputs)
 *
 * Call it once per control period (1 kHz on every board; dt_s = 0.001) with the inputs the
 * board collected since the previous call. It never reads a clock, never allocates, never
 * blocks, includes no OS header and uses float32 only. Per step, in order:
 *   1. speed estimator (speed_est.h) from the 32-bit encoder count
 *   2. vibration monitor (vibmon.h) from the probes
 *   2a. sensor guard (sensor_guard.h) on the probes and accelerometers: PROBE_PLAUS,
 *      ACCEL_PLAUS; the rotor's centre (vibmon's per-revolution mean) off the thermal
 *      diagonal -> HOUSING (see fault_causes in ctrl.c)
 *   2b. motor guard (motor_guard.h) on the current sample and the last output: back-EMF
 *      speed, SPEED_PLAUS, FOLLOWING, OVERSPEED_EMF, OVERCURRENT, I2T
 *   3. host commands and set-points (validated: non-finite or out-of-range values are refused
 *      and counted in cmd_rejected; RUN and SET_SPEED also while the host is lost, so the
 *      rotor never starts without a host heartbeat)
 *   3b. set-point schedule (tsched.h): while it is on, the set-points of the following
 *      chambers are the table's entry for the estimated speed; a host set-point frame
 *      (sp_new) turns it off first
 *   4. heater guard (heater_guard.h) on the power applied since the last thermocouple
 *      sample (HEATER_x, HEATER_STUCK_x, CHAMBER_XCHECK), then chamber loops A and B
 *      (chamber.h) on each new thermocouple sample
 *   5. fault causes (with the board's missed periods: OVERRUN) -> supervisor (supervisor.h)
 *      -> state
 *   6. outputs for that state: in BOOT, IDLE and FAULT the motor voltage is 0 and the drive
 *      is disabled; the speed PI is clamped to the current-limit window of the motor guard;
 *      heaters work in IDLE, RUN and HOLD only, their power enables likewise and only for an
 *      enabled chamber. Entering FAULT zeroes every output in the same step.
 * NaN/Inf: a non-finite dt_s rejects the whole step (outputs held, `bad_dt` grows); non-finite
 * sensor values are rejected by the module that gets them (last output held, counted) and
 * after `nonfinite_limit` consecutive bad samples raise CTRL_F_INPUT_INVALID.
 *
 * FAULT also turns the schedule off (after CLEAR_FAULTS the host must turn it on again).
 *
 * Schedule transfer: a table is many frames, so it does not go through ctrl_inputs_t; the
 * board calls ctrl_sched_entry / ctrl_sched_op / ctrl_sched_bad_frame for each received
 * schedule frame, serialised with ctrl_step (the same rule as for filling the inputs).
 *
 * Speed loop: V = V_ff + PI(ref - est) with V_ff = ke w_ref + R/kt (J dw_ref/dt + b w_ref +
 * Tc w_ref / (|w_ref| + w0)), clamped to +/- v_max_V with conditional integration.
 */
#ifndef CTRL_H
#define CTRL_H

#include <stdbool.h>
#include <stdint.h>

#include "chamber.h"
#include "heater_guard.h"
#include "motor_guard.h"
#include "pi.h"
#include "ramp.h"
#include "sensor_guard.h"
#include "speed_est.h"
#include "supervisor.h"
#include "tsched.h"
#include "vibmon.h"

#define CTRL_N_CHAMBERS 2

/** Calibration: every tunable, with its unit. ctrl_calib_default() gives the rig's values. */
typedef struct {
    speed_est_cfg_t est;
    vibmon_cfg_t vib;
    chamber_cfg_t chamber;

    float speed_kp_V_Hz;      /**< [V/Hz] speed PI proportional gain */
    float speed_ki_V_Hz_s;    /**< [V/(Hz s)] speed PI integral gain */
    float v_max_V;            /**< [V] motor voltage limit */
    float motor_R_ohm;        /**< [ohm] feed-forward model: armature resistance */
    float motor_kt_N_m_A;     /**< [N m/A] torque constant */
    float motor_ke_V_s_rad;   /**< [V s/rad] back-emf constant */
    float motor_J_kg_m2;      /**< [kg m^2] total shaft inertia */
    float motor_b_N_m_s;      /**< [N m s/rad] viscous friction */
    float motor_Tc_N_m;       /**< [N m] Coulomb friction */
    float motor_w0_rad_s;     /**< [rad/s] Coulomb smoothing speed */
    float max_target_hz;      /**< [Hz] highest accepted target speed */
    float max_ramp_hz_s;      /**< [Hz/s] highest accepted ramp rate */
    float stop_rate_hz_s;     /**< [Hz/s] deceleration in STOP */
    float stopped_hz;         /**< [Hz] |speed| below which STOP ends */
    float overspeed_hz;       /**< [Hz] over-speed fault threshold */
    float overtemp_degc;      /**< [degC] chamber over-temperature fault threshold */
    float vib_limit_rad;      /**< [rad] per-revolution amplitude fault threshold */
    float can_err_limit;      /**< [errors] leaky-bucket level that raises CTRL_F_CAN_ERRORS */
    float can_err_leak_1_s;   /**< [errors/s] leak rate of that bucket */
    float boot_min_s;         /**< [s] shortest BOOT (estimator settles) */
    uint32_t nonfinite_limit; /**< [steps] consecutive non-finite samples -> INPUT_INVALID */
    uint32_t fault_mask;      /**< [-] causes that force FAULT (others are warnings) */
    float sched_speed_max_hz; /**< [Hz] highest schedule entry speed accepted */
    float sched_hyst_hz;      /**< [Hz] schedule: step down only this far below a break */
    uint32_t host_timeout_us; /**< [us] no HOST_HEARTBEAT for this long: the host is lost */
    float host_lost_stop_rate_hz_s; /**< [Hz/s] deceleration of the ramp to stop on HOST_LOST */
    float host_cmd_rate_hz;         /**< [1/s] host command frames allowed per second, sustained */
    float host_cmd_burst;           /**< [frames] host command frames allowed at once */
    /* motor protection (motor_guard.h; the motor model above is the guard's too) */
    float motor_L_H;        /**< [H] armature inductance (back-EMF estimate) */
    float emf_tau_s;        /**< [s] low-pass of the back-EMF speed */
    float speed_plaus_hz;   /**< [Hz] back-EMF vs encoder speed limit -> SPEED_PLAUS */
    float speed_plaus_s;    /**< [s] time beyond it before SPEED_PLAUS */
    float following_hz;     /**< [Hz] reference vs encoder speed limit at the voltage limit */
    float following_s;      /**< [s] time beyond it before FOLLOWING */
    float overspeed_emf_hz; /**< [Hz] back-EMF over-speed trip -> OVERSPEED_EMF */
    float overcurrent_A;    /**< [A] |current| trip -> OVERCURRENT */
    float overcurrent_s;    /**< [s] time above it before OVERCURRENT */
    float current_limit_A;  /**< [A] firmware current limit (voltage window of the PI) */
    float i2t_rated_A;      /**< [A] continuous current rating -> I2T */
    float i2t_tau_s;        /**< [s] winding thermal time constant of the I2T model */
    float load_tau_s;       /**< [s] low-pass of the load-torque estimate (motor_* model) */
    float load_excess_N_m;  /**< [N m] load torque beyond the nominal drag -> LOAD_TORQUE */
    float load_s;           /**< [s] time above it before LOAD_TORQUE */
    /* heater protection (heater_guard.h; chamber model C, G, P_max, ambient from .chamber) */
    float heater_delay_s;   /**< [s] heater -> air transport delay of the guard's model */
    float heater_tc_lag_s;  /**< [s] thermocouple lag of the guard's model */
    float heater_corr_1_s;  /**< [1/s] correction gain of the judged model */
    float heater_fail_K;    /**< [K] model above measurement -> HEATER_A/B */
    float heater_stuck_K;   /**< [K] measurement above model -> HEATER_STUCK_A/B */
    float chamber_xcheck_K; /**< [K] open-loop residual A - B -> CHAMBER_XCHECK */
    float heater_hold_s;    /**< [s] time beyond a heater limit before the cause */
    float heater_settle_s;  /**< [s] heater guard not judged after its model (re)starts */
    /* sensor plausibility (sensor_guard.h) and the rotor's centre */
    float probe_range_m;        /**< [m] |probe| at or beyond: range end -> PROBE_PLAUS */
    float probe_acc_max_m_s2;   /**< [m/s^2] probe second difference beyond -> PROBE_PLAUS */
    float accel_range_m_s2;     /**< [m/s^2] |accel| at or beyond: range end -> ACCEL_PLAUS */
    float accel_mean_tau_s;     /**< [s] low-pass of the accelerations (their mean) */
    float accel_mean_max_m_s2;  /**< [m/s^2] |mean acceleration| beyond -> ACCEL_PLAUS */
    float sensor_stuck_min_hz;  /**< [Hz] |speed| from which a frozen reading is a fault */
    float sensor_stuck_s;       /**< [s] the same probe/accel reading this long: frozen */
    float sensor_range_s;       /**< [s] at the range end this long: saturated */
    float centre_limit_m;       /**< [m] |centre X - ratio * centre Y| beyond -> HOUSING */
    float centre_thermal_ratio; /**< [-] probe X / probe Y centre shift of a chamber
                                     temperature difference (the thermal diagonal) */
    /* board timing */
    float overrun_limit;    /**< [periods] leaky-bucket level of missed periods -> OVERRUN */
    float overrun_leak_1_s; /**< [periods/s] leak rate of that bucket */
} ctrl_calib_t;

/** What the board collected since the last step. *_new flags mark fresh samples. */
typedef struct {
    uint32_t encoder_count; /**< [counts] 32-bit wrapping count */
    float probe_x_m;        /**< [m] probe displacement, X (0.03 m * alpha) */
    float probe_y_m;        /**< [m] probe displacement, Y */
    bool enc_new;           /**< encoder + probes sampled at the end of this period */
    float accel_x_m_s2;     /**< [m/s^2] upper housing acceleration X */
    float accel_y_m_s2;     /**< [m/s^2] */
    bool accel_new;
    float tc_degc[CTRL_N_CHAMBERS]; /**< [degC] thermocouples A, B */
    bool tc_flag[CTRL_N_CHAMBERS];  /**< plant reports thermocouple fault */
    bool tc_new;                    /**< a thermocouple sample arrived */
    bool plant_contact;             /**< plant reports rotor-bearing contact */
    float motor_current_A;          /**< [A] measured armature current */
    bool current_new;               /**< a current sample arrived */
    uint32_t overruns; /**< [periods] control periods the board missed so far (monotonic) */

    bool sensors_fresh; /**< 1 kHz sensor frames within their timeout */
    bool thermo_fresh;  /**< thermocouple frames within their timeout */
    bool plant_alive;   /**< plant heartbeat within its timeout */
    uint32_t rx_errors; /**< [frames] total receive errors so far (monotonic) */
    bool bus_off;       /**< CAN controller reports bus-off */

    bool estop;                 /**< e-stop asserted (level) */
    bool host_lost;             /**< no fresh host heartbeat (never received, or timed out) */
    bool cmd_rate_high;         /**< host command frames beyond the allowed rate were refused */
    bool host_session_conflict; /**< two host heartbeat sessions live at once (rig_node) */
    bool cmd_new;               /**< a host command arrived */
    uint8_t cmd_request;        /**< CTRL_REQ_* */
    float cmd_target_hz;        /**< [Hz] for RUN / SET_SPEED */
    float cmd_ramp_hz_s;        /**< [Hz/s] for RUN / SET_SPEED */
    bool sp_new;                /**< a set-point frame arrived */
    bool sp_enable[CTRL_N_CHAMBERS];
    float sp_tref_degc[CTRL_N_CHAMBERS]; /**< [degC] */
} ctrl_inputs_t;

typedef struct {
    float motor_voltage_V;               /**< [V] */
    bool drive_enable;                   /**< bridge on */
    float heater_duty[CTRL_N_CHAMBERS];  /**< [-] 0..1 */
    bool heater_enable[CTRL_N_CHAMBERS]; /**< heater supply on (off in FAULT, BOOT, STOP and
                                              for a disabled chamber: cuts a welded heater) */
} ctrl_outputs_t;

typedef struct {
    ctrl_calib_t cal;
    /* derived from cal when it is set (ctrl_init, ctrl_set_calib), not rebuilt every step */
    motor_guard_cfg_t mguard_cfg;
    heater_guard_cfg_t hguard_cfg;
    sensor_guard_cfg_t sguard_cfg;
    tsched_cfg_t sched_cfg;
    supervisor_t sup;
    speed_est_t est;
    vibmon_t vib;
    chamber_t ch[CTRL_N_CHAMBERS];
    tsched_t sched;
    ramp_t ramp;
    pi_t speed_pi;
    motor_guard_t mguard;
    heater_guard_t hguard;
    sensor_guard_t sguard;
    ctrl_outputs_t out;
    uint32_t causes;  /**< fault causes present in the last step */
    float speed_hz;   /**< [Hz] estimated speed */
    float target_hz;  /**< [Hz] commanded target */
    float ramp_hz_s;  /**< [Hz/s] commanded ramp rate */
    float motor_ff_V; /**< [V] feed-forward part of the last motor voltage */
    float can_bucket; /**< [errors] CAN error leaky bucket */
    uint32_t last_rx_errors;
    float overrun_bucket; /**< [periods] missed-period leaky bucket */
    uint32_t last_overruns;
    float tc_dt_s;          /**< [s] time since the last thermocouple sample */
    float vib_dt_s;         /**< [s] time since the last probe sample */
    float boot_s;           /**< [s] time in BOOT with inputs ready */
    uint32_t probe_bad_run; /**< consecutive non-finite probe samples */
    uint64_t uptime_us;     /**< [us] sum of accepted dt */
    uint32_t steps;         /**< accepted steps (grows) */
    uint32_t bad_dt;        /**< steps rejected for a bad dt (grows) */
    uint32_t cmd_rejected;  /**< host commands/set-points refused (grows) */
    uint32_t nonfinite_out; /**< computed outputs that were non-finite (grows; held) */
} ctrl_t;

/** The rig's calibration (values documented in firmware/README.md). */
void ctrl_calib_default(ctrl_calib_t *cal);

/** Check a calibration: 0, or -RIG_EINVAL when a value is non-finite or out of its sane
 * range. */
int ctrl_calib_check(const ctrl_calib_t *cal);

/** Initialise with a copy of *cal (checked: returns -RIG_EINVAL and leaves *c in BOOT with the
 * default calibration if it fails). */
int ctrl_init(ctrl_t *c, const ctrl_calib_t *cal);

/** Replace the calibration between two steps (checked: returns -RIG_EINVAL and keeps the one
 * in use if it fails); the guards' and the schedule's configurations follow it. */
int ctrl_set_calib(ctrl_t *c, const ctrl_calib_t *cal);

/** One control period. See the file comment. */
void ctrl_step(ctrl_t *c, const ctrl_inputs_t *in, float dt_s, ctrl_outputs_t *out);

/** A received schedule entry (HOST_SCHED_ENTRY). @return 0 or tsched_errno(reason) (counted). */
int ctrl_sched_entry(ctrl_t *c, uint8_t table, uint8_t index, uint8_t count, float speed_hz,
                     float setpoint_degc);

/** A schedule operation (HOST_SCHED_COMMIT): TSCHED_OP_COMMIT validates and installs the
 * open transfer of `table` (count, checksum), _ON (follow_a/_b), _OFF, _CLEAR.
 * @return 0 or tsched_errno(reason) (counted). */
int ctrl_sched_op(ctrl_t *c, uint8_t op, uint8_t table, uint8_t count, uint16_t checksum,
                  bool follow_a, bool follow_b);

/** A schedule frame that failed to decode: counted, the open transfer is closed. */
void ctrl_sched_bad_frame(ctrl_t *c);

/** The schedule's configuration derived from the calibration. */
tsched_cfg_t ctrl_sched_cfg(const ctrl_calib_t *cal);

/** The motor, heater and sensor guards' configurations derived from the calibration. */
motor_guard_cfg_t ctrl_motor_guard_cfg(const ctrl_calib_t *cal);
heater_guard_cfg_t ctrl_heater_guard_cfg(const ctrl_calib_t *cal);
sensor_guard_cfg_t ctrl_sensor_guard_cfg(const ctrl_calib_t *cal);

/** Milliseconds since init (wraps after 49 days). */
uint32_t ctrl_uptime_ms(const ctrl_t *c);

#endif /* CTRL_H */
