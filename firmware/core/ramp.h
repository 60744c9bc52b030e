/*
 * ramp - constant-acceleration reference generator (e.g. 0 -> 20 Hz in 25 s = 0.8 Hz/s).
 *
 * The output moves toward the target at exactly `rate` per second and stops on the target
 * without overshoot. acc is the reference's acceleration during the step (for feed-forward):
 * +/-rate while moving, 0 on the target or in hold (the output is frozen; the target is kept).
 */
#ifndef RAMP_H
#define RAMP_H

#include <stdbool.h>

#include "rig_errno.h"

typedef struct {
    float out;    /**< [u] reference output */
    float target; /**< [u] where the ramp goes */
    float rate;   /**< [u/s] magnitude of the slope, > 0 */
    float acc;    /**< [u/s] slope applied in the last step */
    bool hold;    /**< output frozen */
} ramp_t;

/** Start at out (target = out, no motion). */
void ramp_reset(ramp_t *r, float out);

/** New target and slope; a non-finite value or rate <= 0 is ignored (returns -RIG_EINVAL,
 * else 0). */
int ramp_set(ramp_t *r, float target, float rate);

/** Advance by dt_s (> 0, finite; otherwise no change); returns out. */
float ramp_step(ramp_t *r, float dt_s);

#endif /* RAMP_H */
