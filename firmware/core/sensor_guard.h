/*
 * sensor_guard - plausibility of the proximity probes and the housing accelerometers
 * (float32).
 *
 * What the sensors can physically show bounds what they may read. Per probe (X, Y: 0.03 m *
 * the rotor tilt) and per accelerometer (upper housing X, Y), on each fresh sample:
 *
 *  - PROBE: a jump. The second difference of a probe, 2 ((p2 - p1)/dt2 - (p1 - p0)/dt1) /
 *    (dt1 + dt2), is the acceleration of the rotor at the probe. A rotor within the probe
 *    range (1 mm) at the over-speed trip (25 Hz) reaches (2 pi 25 Hz)^2 1 mm = 25 m/s^2;
 *    beyond probe_acc_max_m_s2 the reading moved in a way no rotor does (an offset, a
 *    saturation step, electrical noise). The cause is present in the step that sees the jump
 *    (a lasting offset then shows in the rotor's centre: CTRL_F_HOUSING, ctrl.c).
 *  - PROBE: at the range end. |p| >= probe_range_m for range_s: the probe cannot measure.
 *  - PROBE / ACCEL: frozen. The same reading for stuck_s while |speed| >= stuck_min_hz: a
 *    turning rotor moves the probes (imbalance, magnet eccentricity) and shakes the housing
 *    every sample. At rest both are legitimately quiet, so the check is not armed there.
 *  - ACCEL: a mean. The housing oscillates about its position, so its mean acceleration is 0:
 *    a first-order low-pass (accel_mean_tau_s) of the reading is the change of the housing
 *    velocity over that time divided by it, at most 2 v / tau for a housing vibrating at v
 *    (0.16 m/s in the normal runs: 1.6 m/s^2 at 0.1 s). Beyond accel_mean_max_m_s2: an offset.
 *  - ACCEL: at the range end. |a| >= accel_range_m_s2 for range_s.
 *
 * Non-finite samples are skipped (ctrl.c counts them for INPUT_INVALID) and restart the jump
 * history of that probe. Causes (SENSOR_GUARD_C_*) are those present after the last step; the
 * supervisor latches them.
 */
#ifndef SENSOR_GUARD_H
#define SENSOR_GUARD_H

#include <stdbool.h>
#include <stdint.h>

#include "rig_errno.h"

#define SENSOR_GUARD_C_PROBE (1u << 0)
#define SENSOR_GUARD_C_ACCEL (1u << 1)

typedef struct {
    float probe_range_m;       /**< [m] |probe| at or beyond: its range end */
    float probe_acc_max_m_s2;  /**< [m/s^2] probe second difference beyond: a jump */
    float accel_range_m_s2;    /**< [m/s^2] |accel| at or beyond: its range end */
    float accel_mean_tau_s;    /**< [s] low-pass of the acceleration (its mean) */
    float accel_mean_max_m_s2; /**< [m/s^2] |low-passed acceleration| beyond: an offset */
    float stuck_min_hz;        /**< [Hz] |speed| from which a frozen reading is a fault */
    float stuck_s;             /**< [s] the same reading this long: frozen */
    float range_s;             /**< [s] at the range end this long: saturated */
} sensor_guard_cfg_t;

/** One channel (a probe or an accelerometer axis). */
typedef struct {
    float last;      /**< last finite reading */
    float prev;      /**< the one before (probes) */
    float dt_last_s; /**< [s] time between prev and last */
    float stuck_t_s; /**< [s] time the reading has not changed (while armed) */
    float range_t_s; /**< [s] time at the range end */
    float mean;      /**< low-passed reading (accelerometers) */
    uint8_t n;       /**< finite samples in the history (0..2) */
    bool bad;        /**< the last sample was implausible */
} sensor_guard_ch_t;

#define SENSOR_GUARD_N 4 /* probe X, probe Y, accel X, accel Y */

typedef struct {
    sensor_guard_ch_t ch[SENSOR_GUARD_N];
    float dt_s[2];   /**< [s] time since the last probe / accelerometer sample */
    uint32_t causes; /**< SENSOR_GUARD_C_* present after the last step */
} sensor_guard_t;

typedef struct {
    float probe_m[2];    /**< [m] probe X, Y */
    bool probe_new;      /**< fresh probe samples */
    float accel_m_s2[2]; /**< [m/s^2] accelerometer X, Y */
    bool accel_new;      /**< fresh accelerometer samples */
    float speed_hz;      /**< [Hz] estimated shaft speed */
} sensor_guard_in_t;

/** 0, or -RIG_EINVAL when a value is non-finite or not positive. */
int sensor_guard_cfg_check(const sensor_guard_cfg_t *cfg);

void sensor_guard_init(sensor_guard_t *g);

/** One control step of dt_s; returns the causes present now (also in g->causes). */
uint32_t sensor_guard_step(sensor_guard_t *g, const sensor_guard_cfg_t *cfg,
                           const sensor_guard_in_t *in, float dt_s);

#endif /* SENSOR_GUARD_H */
