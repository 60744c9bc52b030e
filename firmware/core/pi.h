/*
 * pi - PI controller with feed-forward, output limits and anti-windup (float32).
 *
 *   u = ff + kp * e + I,   out = clamp(u, out_min, out_max)
 *   I integrates ki * e * dt only when that does not drive a saturated output further
 *   (conditional integration), and I itself is clamped to [out_min - out_max, out_max - out_min].
 * A non-finite e, ff or dt_s, or dt_s <= 0, is rejected: the last output is returned unchanged,
 * the integrator is untouched and `rejected` grows.
 */
#ifndef PI_H
#define PI_H

#include <stdbool.h>
#include <stdint.h>

typedef struct {
    float kp;      /**< [out/err] proportional gain */
    float ki;      /**< [out/(err s)] integral gain */
    float out_min; /**< [out] lower output limit */
    float out_max; /**< [out] upper output limit */
} pi_cfg_t;

typedef struct {
    float integ;       /**< [out] integrator */
    float out;         /**< [out] last output */
    bool saturated;    /**< the last output was clamped */
    uint32_t rejected; /**< non-finite inputs rejected (grows) */
} pi_t;

/** Reset the integrator to integ and the held output to out. */
void pi_reset(pi_t *pi, float integ, float out);

/** One update; returns the (clamped) output, or the held one for rejected inputs. */
float pi_update(pi_t *pi, const pi_cfg_t *cfg, float err, float ff, float dt_s);

#endif /* PI_H */
