/*
 * speed_est - shaft speed from a 32-bit wrapping encoder count: a third-order tracking
 * observer (position, velocity, acceleration), so a constant acceleration is tracked without
 * a velocity lag.
 *
 * The position is kept as a uint32 count plus a float fraction in [-0.5, 0.5], so float32 keeps
 * full resolution for any run length, and the count may wrap modulo 2^32 at any time.
 * Quantisation-aware: the measurement is the integer count; the innovation is the count
 * minus the estimated position, and the observer's bandwidth (triple pole p) sets the
 * trade-off between quantisation noise and lag.
 *
 *   predict: pos += vel dt + acc dt^2/2, vel += acc dt
 *   correct: e = count - pos; pos += 3p dt e; vel += 3p^2 dt e; acc += p^3 dt e
 * A jump of more than `resync_counts` (lost frames, a board reset) re-initialises the
 * observer at the new count with zero speed and counts a resync.
 */
#ifndef SPEED_EST_H
#define SPEED_EST_H

#include <stdbool.h>
#include <stdint.h>

typedef struct {
    float counts_per_rev; /**< [counts/rev] 2000 for the rig's quadrature encoder */
    float pole_rad_s;     /**< [rad/s] observer triple pole p */
    float resync_counts;  /**< [counts] innovation that forces a re-initialisation */
} speed_est_cfg_t;

typedef struct {
    uint32_t pos_int;  /**< [counts] integer part of the estimated position */
    float pos_frac;    /**< [counts] fraction, |pos_frac| <= 0.5 */
    float vel_cps;     /**< [counts/s] */
    float acc_cps2;    /**< [counts/s^2] */
    float innov;       /**< [counts] last innovation */
    bool init;         /**< a count has been seen */
    uint32_t resyncs;  /**< re-initialisations (grows) */
    uint32_t rejected; /**< bad dt rejected (grows) */
} speed_est_t;

void speed_est_reset(speed_est_t *s);

/**
 * One step of dt_s. have_sample: count is a new encoder sample taken at the end of this step
 * (otherwise the observer only predicts).
 */
void speed_est_update(speed_est_t *s, const speed_est_cfg_t *cfg, uint32_t count, bool have_sample,
                      float dt_s);

/** Estimated speed [Hz] (revolutions per second). */
float speed_est_hz(const speed_est_t *s, const speed_est_cfg_t *cfg);

#endif /* SPEED_EST_H */
