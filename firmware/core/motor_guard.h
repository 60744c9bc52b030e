/*
 * motor_guard - protection of the drive from the motor's own measurements (float32).
 *
 * Every step the guard takes the measured armature current i, the voltage the drive applied
 * during the period that current ended (the previous step's output, V_prev), whether the drive
 * was enabled for that period, the encoder speed estimate and the speed reference, and gives
 * the fault causes it sees now (MOTOR_GUARD_C_* bits, mapped to CTRL_F_* by ctrl.c):
 *
 *  - back-EMF estimate, independent of the encoder: e = V_prev - R i_mean - L di/dt over the
 *    period (i_mean the mean of its two current samples), speed
 *    w_emf = e / ke, low-passed with emf_tau_s (only while the drive was on for the period;
 *    with the bridge off the terminals float and the estimate follows the encoder instead);
 *  - SPEED_PLAUS: |f_emf - f_encoder| > plaus_hz for plaus_s (a frozen, slipping or
 *    miscounting encoder, an open winding);
 *  - FOLLOWING: the speed loop's output is at its limit (supply or current limit) and
 *    |f_ref - f_encoder| > follow_hz for follow_s (jammed shaft, open circuit, lost drive);
 *  - OVERSPEED_EMF: |f_emf| > overspeed_emf_hz (the over-speed trip that needs no encoder);
 *  - OVERCURRENT: |i| > overcurrent_A for overcurrent_s (the drive at its chopper limit);
 *  - I2T: the winding heating model th' = (i^2 - th) / i2t_tau_s above i2t_rated_A^2 (the
 *    continuous rating); it cools down with the drive off, and the cause stays until it has.
 *  - LOAD: a load-torque (disturbance) estimate, the drive's torque minus the nominal drag
 *    and the inertia's share, T_load = LP(kt i - J dw/dt - b w - Tc w / (|w| + w0)) with
 *    w the encoder speed [rad/s], dw/dt its change over the period and LP a first-order
 *    low-pass of load_tau_s (only while the drive was on for the period; reset to 0 with it
 *    off); |T_load| > load_excess_N_m for load_s (an extra load, a dragging bearing, a
 *    rub the drive still carries).
 *
 * Current limit in the firmware: motor_guard_v_window() gives the voltage window
 * [h - R ilimit_A, h + R ilimit_A] around h = V_prev - R i (the back-EMF as the end-of-period
 * current sees it), so the speed loop never commands more than ilimit_A (the clamp of the PI
 * output, with its anti-windup). The current settles with L/R < 1 ms, so the window is stable
 * at the 1 kHz step (an error contracts by ~0.37 per step for L/R = 0.5 ms).
 *
 * With no current sample yet (have_i false), SPEED_PLAUS, OVERSPEED_EMF, OVERCURRENT and I2T
 * are not judged: the board's sensor timeout (SENSOR_STALE) covers a missing frame. A
 * non-finite current sample is ignored and counted in `nonfinite`.
 */
#ifndef MOTOR_GUARD_H
#define MOTOR_GUARD_H

#include <stdbool.h>
#include <stdint.h>

#include "rig_errno.h"

#define MOTOR_GUARD_C_FOLLOWING     (1u << 0)
#define MOTOR_GUARD_C_SPEED_PLAUS   (1u << 1)
#define MOTOR_GUARD_C_OVERSPEED_EMF (1u << 2)
#define MOTOR_GUARD_C_OVERCURRENT   (1u << 3)
#define MOTOR_GUARD_C_I2T           (1u << 4)
#define MOTOR_GUARD_C_LOAD          (1u << 5)

typedef struct {
    float R_ohm;            /**< [ohm] armature resistance (the motor model's) */
    float L_H;              /**< [H] armature inductance */
    float ke_V_s_rad;       /**< [V s/rad] back-EMF constant */
    float emf_tau_s;        /**< [s] low-pass of the back-EMF speed */
    float plaus_hz;         /**< [Hz] back-EMF vs encoder speed difference limit */
    float plaus_s;          /**< [s] time above it before SPEED_PLAUS */
    float follow_hz;        /**< [Hz] reference vs encoder speed difference limit */
    float follow_s;         /**< [s] time above it with the output limited before FOLLOWING */
    float overspeed_emf_hz; /**< [Hz] back-EMF over-speed trip */
    float overcurrent_A;    /**< [A] |current| trip level */
    float overcurrent_s;    /**< [s] time above it before OVERCURRENT */
    float ilimit_A;         /**< [A] the firmware's current limit (voltage window) */
    float i2t_rated_A;      /**< [A] continuous current rating (I2T trip at its square) */
    float i2t_tau_s;        /**< [s] winding thermal time constant of the I2T model */
    float kt_N_m_A;         /**< [N m/A] torque constant */
    float J_kg_m2;          /**< [kg m^2] inertia the motor drives (rotor + motor) */
    float b_N_m_s;          /**< [N m s/rad] nominal viscous drag */
    float Tc_N_m;           /**< [N m] nominal Coulomb drag */
    float w0_rad_s;         /**< [rad/s] smoothing speed of the Coulomb drag */
    float load_tau_s;       /**< [s] low-pass of the load-torque estimate */
    float load_excess_N_m;  /**< [N m] |load torque| limit -> LOAD */
    float load_s;           /**< [s] time above it before LOAD */
} motor_guard_cfg_t;

typedef struct {
    float i_A;          /**< [A] last finite current sample */
    float emf_V;        /**< [V] last back-EMF estimate */
    float hold_V;       /**< [V] V_prev - R i: the voltage that holds the current (window centre) */
    float emf_hz;       /**< [Hz] low-passed back-EMF speed */
    float i2t_A2;       /**< [A^2] winding heating state */
    float plaus_t_s;    /**< [s] time the plausibility limit has been exceeded */
    float follow_t_s;   /**< [s] time the following limit has been exceeded */
    float oc_t_s;       /**< [s] time above the overcurrent level */
    float w_rad_s;      /**< [rad/s] encoder speed of the last step (NaN: none yet) */
    float load_N_m;     /**< [N m] load-torque estimate beyond the nominal drag */
    float load_t_s;     /**< [s] time above the load limit */
    bool have_i;        /**< a finite current sample was seen */
    bool emf_valid;     /**< the drive was on for the last period: emf_V is a measurement */
    uint32_t causes;    /**< MOTOR_GUARD_C_* present after the last step */
    uint32_t nonfinite; /**< non-finite current samples ignored (grows) */
} motor_guard_t;

/** Per-step inputs. */
typedef struct {
    float current_A;  /**< [A] measured armature current */
    bool current_new; /**< current_A is a fresh sample */
    float v_prev_V;   /**< [V] voltage commanded for the period that just ended */
    bool drive_prev;  /**< the drive was enabled for that period */
    float speed_hz;   /**< [Hz] encoder speed estimate */
    float ref_hz;     /**< [Hz] speed reference of the last period */
    bool limited;     /**< the speed loop's output was clamped in the last period */
} motor_guard_in_t;

/** 0, or -RIG_EINVAL when a value is non-finite or not positive (L_H, J_kg_m2, b_N_m_s,
 * Tc_N_m and load_s may be 0). */
int motor_guard_cfg_check(const motor_guard_cfg_t *cfg);

void motor_guard_init(motor_guard_t *g);

/** One step of dt_s; returns the causes present now (also kept in g->causes). */
uint32_t motor_guard_step(motor_guard_t *g, const motor_guard_cfg_t *cfg,
                          const motor_guard_in_t *in, float dt_s);

/** The voltage window of the firmware current limit (call after motor_guard_step). With the
 * drive off for the last period it is centred on ke w_enc; a board without a current
 * measurement (no sample ever) gets no window (-inf, +inf): the drive's own limit remains. */
void motor_guard_v_window(const motor_guard_t *g, const motor_guard_cfg_t *cfg, float speed_hz,
                          float *v_lo_V, float *v_hi_V);

#endif /* MOTOR_GUARD_H */
