/*
 * heater_guard - heater effectiveness, stuck heater and chamber cross-check (float32).
 *
 * Per chamber the guard runs the chamber's own first-order model on the heater power that
 * was really applied (duty x heater_max_W, 0 while the heater-power enable was off):
 *
 *   C dTa/dt = P(t - delay_s) - G (Ta - T_amb),   dTtc/dt = (Ta - Ttc) / tc_lag_s
 *
 * twice: once corrected toward the thermocouple (gain corr_1_s on the air state: residual
 * r = Ttc_model - T_meas, its steady error to an ambient error dT is dT (G/C) / (G/C +
 * corr_1_s), 6 % with the defaults) and once open loop (residual r0, which follows the
 * ambient error fully but the same way in both chambers).
 *
 *  - HEATER_x (heater ineffective): r > fail_K for hold_s: the air did not warm as the
 *    applied power says (heater failed open, a thermocouple that left its chamber and reads
 *    low while the loop heats, a supply failure);
 *  - HEATER_STUCK_x: r < -stuck_K for hold_s: the measurement warms more than the applied
 *    power can explain (heater welded on while commanded off); the board's heater-power
 *    enable output cuts such a heater (ctrl.c turns it off in FAULT);
 *  - CHAMBER_XCHECK: |r0_A - r0_B| > xcheck_K for hold_s, both chambers measured: a slow
 *    divergence of one chamber from its model (a detached thermocouple drifting away from
 *    its air while the loop follows it) that a common cause (ambient) cannot produce.
 *
 * Call heater_guard_step() once per thermocouple sample with the time since the previous one.
 * A chamber without a valid measurement (no sample yet, thermocouple fault) is not judged;
 * when it comes back both of its models restart at the measurement and it is judged again
 * after settle_s. The power delay line always runs (at the sample period, HEATER_GUARD_DELAY_MAX
 * samples at most).
 */
#ifndef HEATER_GUARD_H
#define HEATER_GUARD_H

#include <stdbool.h>
#include <stdint.h>

#include "rig_errno.h"

#define HEATER_GUARD_N         2
#define HEATER_GUARD_DELAY_MAX 64 /**< [samples] delay line capacity (0.64 s at 100 Hz) */

#define HEATER_GUARD_C_FAIL_A  (1u << 0)
#define HEATER_GUARD_C_FAIL_B  (1u << 1)
#define HEATER_GUARD_C_STUCK_A (1u << 2)
#define HEATER_GUARD_C_STUCK_B (1u << 3)
#define HEATER_GUARD_C_XCHECK  (1u << 4)

typedef struct {
    float model_C_J_K;  /**< [J/K] chamber heat capacity */
    float model_G_W_K;  /**< [W/K] loss conductance to ambient */
    float heater_max_W; /**< [W] heater power at duty 1 */
    float ambient_degc; /**< [degC] assumed ambient */
    float delay_s;      /**< [s] heater -> air transport delay */
    float tc_lag_s;     /**< [s] thermocouple lag */
    float corr_1_s;     /**< [1/s] correction gain of the judged model */
    float fail_K;       /**< [K] model above measurement -> HEATER_x */
    float stuck_K;      /**< [K] measurement above model -> HEATER_STUCK_x */
    float xcheck_K;     /**< [K] difference of the open-loop residuals -> CHAMBER_XCHECK */
    float hold_s;       /**< [s] time beyond a limit before the cause is present */
    float settle_s;     /**< [s] not judged after a (re)start of the models */
} heater_guard_cfg_t;

typedef struct {
    float air_degc;                       /**< [degC] corrected model: air */
    float tc_degc;                        /**< [degC] corrected model: thermocouple */
    float air0_degc;                      /**< [degC] open-loop model: air */
    float tc0_degc;                       /**< [degC] open-loop model: thermocouple */
    float resid_K;                        /**< [K] r = tc_degc - measurement */
    float resid0_K;                       /**< [K] r0 = tc0_degc - measurement */
    float settle_t_s;                     /**< [s] time since the models (re)started */
    float fail_t_s;                       /**< [s] time r > fail_K */
    float stuck_t_s;                      /**< [s] time r < -stuck_K */
    bool running;                         /**< models running on valid measurements */
    float line_W[HEATER_GUARD_DELAY_MAX]; /**< [W] applied power, newest at pos - 1 */
} heater_guard_ch_t;

typedef struct {
    heater_guard_ch_t ch[HEATER_GUARD_N];
    uint32_t line_pos; /**< delay line write position */
    float xcheck_t_s;  /**< [s] time |r0_A - r0_B| > xcheck_K */
    uint32_t causes;   /**< HEATER_GUARD_C_* present after the last step */
} heater_guard_t;

typedef struct {
    float meas_degc[HEATER_GUARD_N]; /**< [degC] thermocouple samples */
    bool valid[HEATER_GUARD_N];      /**< the sample is finite and the thermocouple sound */
    float power_W[HEATER_GUARD_N];   /**< [W] heater power applied since the last sample */
} heater_guard_in_t;

/** 0, or -RIG_EINVAL when a value is non-finite or out of range. */
int heater_guard_cfg_check(const heater_guard_cfg_t *cfg);

void heater_guard_init(heater_guard_t *g);

/** One thermocouple sample dt_s after the previous one; returns the causes present now. */
uint32_t heater_guard_step(heater_guard_t *g, const heater_guard_cfg_t *cfg,
                           const heater_guard_in_t *in, float dt_s);

#endif /* HEATER_GUARD_H */
