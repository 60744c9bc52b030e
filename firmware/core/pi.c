#include "pi.h"

#include "ctrl_util.h"

void pi_reset(pi_t *pi, float integ, float out)
{
    pi->integ = integ;
    pi->out = out;
    pi->saturated = false;
}

float pi_update(pi_t *pi, const pi_cfg_t *cfg, float err, float ff, float dt_s)
{
    if (!ctrl_finite(err) || !ctrl_finite(ff) || !ctrl_finite(dt_s) || dt_s <= 0.0f) {
        ctrl_inc(&pi->rejected);
        return pi->out;
    }
    const float p = cfg->kp * err;
    const float span = cfg->out_max - cfg->out_min;
    const float integ_new = ctrl_clampf(pi->integ + cfg->ki * err * dt_s, -span, span);
    const float u_new = ff + p + integ_new;
    const bool winds_up = (u_new > cfg->out_max && integ_new > pi->integ) ||
                          (u_new < cfg->out_min && integ_new < pi->integ);
    if (!winds_up) {
        pi->integ = integ_new;
    }
    const float u = ff + p + pi->integ;
    pi->out = ctrl_clampf(u, cfg->out_min, cfg->out_max);
    pi->saturated = u > cfg->out_max || u < cfg->out_min;
    return pi->out;
}
