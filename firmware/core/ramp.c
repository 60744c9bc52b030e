#include "ramp.h"

#include "ctrl_util.h"

void ramp_reset(ramp_t *r, float out)
{
    r->out = out;
    r->target = out;
    r->acc = 0.0f;
    r->hold = false;
    if (!(r->rate > 0.0f)) {
        r->rate = 1.0f;
    }
}

int ramp_set(ramp_t *r, float target, float rate)
{
    if (!ctrl_finite(target) || !ctrl_finite(rate) || rate <= 0.0f) {
        return -RIG_EINVAL;
    }
    r->target = target;
    r->rate = rate;
    return 0;
}

float ramp_step(ramp_t *r, float dt_s)
{
    r->acc = 0.0f;
    if (r->hold || !ctrl_finite(dt_s) || dt_s <= 0.0f) {
        return r->out;
    }
    const float step = r->rate * dt_s;
    const float d = r->target - r->out;
    if (d > step) {
        r->out += step;
        r->acc = r->rate;
    } else if (d < -step) {
        r->out -= step;
        r->acc = -r->rate;
    } else {
        r->acc = d / dt_s;
        r->out = r->target;
    }
    return r->out;
}
