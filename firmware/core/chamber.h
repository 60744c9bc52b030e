/*
 * chamber - temperature loop of one heat chamber (heater duty from its thermocouple).
 *
 * Two degrees of freedom, because the chamber can only heat (no cooling) and a step must
 * neither overshoot nor undershoot:
 *  1. Reference shaping: the active reference r moves toward the set-point with
 *     dr/dt = clamp((target - r) / ref_tau_s, -ref_rate_dn, +ref_rate_up). With
 *     ref_tau_s equal to the chamber's own time constant C/G the downward trajectory needs
 *     exactly the steady-state heat at its end, so it stays reachable without cooling.
 *     Fast mode (chamber_set_fast; used while the speed schedule drives the set-point, whose
 *     planner needs the chamber as fast as it physically is): dr/dt = (target - r) /
 *     fast_tau_s, limited upward to fast_headroom_up * (heater_max_W - P_hold(r)) / C and
 *     downward to fast_headroom_dn * P_hold(r) / C, with P_hold(r) = G (r - T_amb): a fraction
 *     of the heater power left above the holding power, and of free cooling (heater off, the
 *     only cooling there is). So the feed-forward stays inside [0, P_max] (with room for the
 *     PI upward), the air can follow the reference, and r never passes the target in a step.
 *  2. Model feed-forward P_ff = C dr/dt + G (r - T_amb) (the chamber's first-order model, with
 *     calibrated C, G and ambient), plus a PI on the error between the reference passed
 *     through meas_lag_s (transport delay + thermocouple lag) and the measurement. The PI
 *     integrates conditionally (pi.h), so the heater's [0, P_max] limits never wind it up.
 * Output: duty = P / heater_max_W in [0, 1].
 *
 * Thermocouple fault detection (the sticky fault lives in the supervisor): the plant's fault
 * flag, a reading outside [tc_min_degc, tc_max_degc], `tc_bad_limit` consecutive non-finite
 * samples, or a reading frozen to the same value for tc_frozen_s (0 disables). A non-finite
 * sample is rejected: the duty is held and `nonfinite` grows.
 * Update rate: call chamber_step() once per new thermocouple sample with the time since the
 * previous call.
 */
#ifndef CHAMBER_H
#define CHAMBER_H

#include <stdbool.h>
#include <stdint.h>

#include "pi.h"
#include "rig_errno.h"

typedef struct {
    float kp_W_K;           /**< [W/K] proportional gain */
    float ki_W_K_s;         /**< [W/(K s)] integral gain */
    float heater_max_W;     /**< [W] heater power at duty 1 */
    float model_C_J_K;      /**< [J/K] chamber heat capacity (feed-forward model) */
    float model_G_W_K;      /**< [W/K] loss conductance (feed-forward model) */
    float ambient_degc;     /**< [degC] assumed ambient (feed-forward model) */
    float ref_tau_s;        /**< [s] reference shaping time constant */
    float ref_rate_up;      /**< [K/s] fastest rise of the reference */
    float ref_rate_dn;      /**< [K/s] fastest fall of the reference */
    float meas_lag_s;       /**< [s] lag of the reference the measurement is compared with */
    float fast_tau_s;       /**< [s] fast mode: time constant of the reference */
    float fast_headroom_up; /**< [-] fast mode: fraction (0, 1] of the spare heater power */
    float fast_headroom_dn; /**< [-] fast mode: fraction (0, 1] of the free-cooling rate */
    float tref_min_degc;    /**< [degC] lowest accepted set-point */
    float tref_max_degc;    /**< [degC] highest accepted set-point */
    float tc_min_degc;      /**< [degC] plausible thermocouple range, low */
    float tc_max_degc;      /**< [degC] plausible thermocouple range, high */
    float tc_frozen_s;      /**< [s] identical readings for this long = fault; 0 = off */
    uint32_t tc_bad_limit;  /**< [samples] consecutive non-finite samples = fault */
} chamber_cfg_t;

typedef struct {
    pi_t pi;
    bool enabled;         /**< loop on (otherwise duty 0, reference tracks the measurement) */
    bool fast;            /**< reference by the fast-mode rule (see above) */
    float target_degc;    /**< [degC] set-point */
    float ref_degc;       /**< [degC] shaped reference */
    float ref_lag_degc;   /**< [degC] reference through meas_lag_s */
    float meas_degc;      /**< [degC] last finite measurement */
    float duty;           /**< [-] output 0..1 */
    float frozen_s;       /**< [s] time the reading has not changed */
    bool have_meas;       /**< a finite measurement was seen */
    bool tc_fault;        /**< fault condition present now */
    uint32_t bad_run;     /**< consecutive non-finite samples */
    uint32_t nonfinite;   /**< non-finite samples rejected (grows) */
    uint32_t rejected_sp; /**< set-points rejected (grows) */
} chamber_t;

void chamber_init(chamber_t *c);

/** Set-point and enable. A set-point outside [tref_min, tref_max] or non-finite is rejected
 * (returns -RIG_ERANGE, counted, nothing changes); else 0. */
int chamber_set(chamber_t *c, const chamber_cfg_t *cfg, bool enable, float target_degc);

/** Select the reference shaping: fast mode (true) or the normal one (false). The
 * reference itself is continuous across a change (no jump in the set-point it tracks). */
void chamber_set_fast(chamber_t *c, bool fast);

/** Check the configuration's fast-mode fields: 0, or -RIG_EINVAL (non-finite, tau <= 0, a headroom
 * outside (0, 1], or a model with C <= 0 or G < 0, which the rate limits divide by). */
int chamber_cfg_check_fast(const chamber_cfg_t *cfg);

/**
 * One update with a new thermocouple sample, dt_s since the previous one. run = the supervisor
 * lets the heater work (otherwise duty 0 and the loop resets to bumpless start).
 * @return the heater duty [0, 1].
 */
float chamber_step(chamber_t *c, const chamber_cfg_t *cfg, float tc_degc, bool tc_flag, bool run,
                   float dt_s);

#endif /* CHAMBER_H */
