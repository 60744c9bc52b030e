/*
 * vibmon - per-revolution vibration amplitude of the rotor tilts alpha and beta from the two
 * proximity probes (which see 0.03 m * alpha and 0.03 m * beta at the probe height).
 *
 * Over each shaft revolution (counted from the encoder: |count - count at window start| >=
 * counts_per_rev) it tracks max and min of alpha and beta; at the end of the revolution
 * amplitude = (max - min) / 2, and the mean of the window's samples: the rotor's centre (where
 * it sits at rest and about which it whirls; a broken housing spring shifts it). When the shaft
 * turns slower than one revolution per window_timeout_s the window closes on the timeout instead,
 * so the amplitude stays current at standstill. Non-finite probe samples are skipped and counted.
 */
#ifndef VIBMON_H
#define VIBMON_H

#include <stdbool.h>
#include <stdint.h>

typedef struct {
    float probe_height_m;   /**< [m] probe height above the pivot */
    float counts_per_rev;   /**< [counts/rev] */
    float window_timeout_s; /**< [s] longest window */
} vibmon_cfg_t;

typedef struct {
    float a_max, a_min, b_max, b_min; /**< [rad] extremes in the open window */
    float a_sum, b_sum;               /**< [rad] sums over the open window */
    float n;                          /**< samples in the open window */
    uint32_t win_start;               /**< [counts] encoder count at window start */
    float win_s;                      /**< [s] window age */
    bool win_open;                    /**< the window has at least one sample */
    float amp_alpha_rad;              /**< [rad] last closed window */
    float amp_beta_rad;               /**< [rad] */
    float mean_alpha_rad;             /**< [rad] mean of the last closed window */
    float mean_beta_rad;              /**< [rad] */
    uint32_t revs;                    /**< windows closed by a full revolution (grows) */
    uint32_t nonfinite;               /**< probe samples skipped (grows) */
} vibmon_t;

void vibmon_init(vibmon_t *v);

/** One probe sample at encoder count `count`, dt_s since the previous sample. */
void vibmon_update(vibmon_t *v, const vibmon_cfg_t *cfg, uint32_t count, float probe_x_m,
                   float probe_y_m, float dt_s);

#endif /* VIBMON_H */
