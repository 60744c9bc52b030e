/* Small float32 helpers of the controller core (header only, no state). */
#ifndef CTRL_UTIL_H
#define CTRL_UTIL_H

#include <math.h>
#include <stdbool.h>
#include <stdint.h>

#include "rig_errno.h"

static inline float ctrl_clampf(float v, float lo, float hi)
{
    return v < lo ? lo : (v > hi ? hi : v);
}

static inline bool ctrl_finite(float v)
{
    return isfinite(v) != 0;
}

/* Saturating increment of a monotonically growing counter. */
static inline void ctrl_inc(uint32_t *c)
{
    if (*c != UINT32_MAX) {
        ++*c;
    }
}

#endif /* CTRL_UTIL_H */
