#include "chamber.h"

#include "ctrl_util.h"

void chamber_init(chamber_t *c)
{
    *c = (chamber_t){0};
}

int chamber_set(chamber_t *c, const chamber_cfg_t *cfg, bool enable, float target_degc)
{
    if (!ctrl_finite(target_degc) || target_degc < cfg->tref_min_degc ||
        target_degc > cfg->tref_max_degc) {
        ctrl_inc(&c->rejected_sp);
        return -1;
    }
    c->target_degc = target_degc;
    c->enabled = enable;
    return 0;
}

static void detect_tc_fault(chamber_t *c, const chamber_cfg_t *cfg, float tc, bool flag, float dt_s)
{
    bool fault = flag;
    if (!ctrl_finite(tc)) {
        ctrl_inc(&c->nonfinite);
        ++c->bad_run;
        fault = fault || c->bad_run >= cfg->tc_bad_limit;
    } else {
        c->bad_run = 0;
        if (c->have_meas && tc == c->meas_degc) {
            c->frozen_s += dt_s;
        } else {
            c->frozen_s = 0.0f;
        }
        fault = fault || tc < cfg->tc_min_degc || tc > cfg->tc_max_degc;
        fault = fault || (cfg->tc_frozen_s > 0.0f && c->frozen_s >= cfg->tc_frozen_s);
        c->meas_degc = tc;
        c->have_meas = true;
    }
    c->tc_fault = fault;
}

float chamber_step(chamber_t *c, const chamber_cfg_t *cfg, float tc_degc, bool tc_flag, bool run,
                   float dt_s)
{
    if (!ctrl_finite(dt_s) || dt_s <= 0.0f) {
        return c->duty;
    }
    detect_tc_fault(c, cfg, tc_degc, tc_flag, dt_s);
    if (!ctrl_finite(tc_degc)) {
        return c->duty; /* rejected: hold */
    }
    if (!run || !c->enabled || c->tc_fault) {
        /* off: the reference restarts from the measurement (bumpless) */
        c->ref_degc = tc_degc;
        c->ref_lag_degc = tc_degc;
        pi_reset(&c->pi, 0.0f, 0.0f);
        c->duty = 0.0f;
        return c->duty;
    }
    const float d = (c->target_degc - c->ref_degc) / cfg->ref_tau_s;
    const float rdot = ctrl_clampf(d, -cfg->ref_rate_dn, cfg->ref_rate_up);
    c->ref_degc += rdot * dt_s;
    const float a = dt_s / (cfg->meas_lag_s + dt_s);
    c->ref_lag_degc += a * (c->ref_degc - c->ref_lag_degc);
    const float ff = cfg->model_C_J_K * rdot + cfg->model_G_W_K * (c->ref_degc - cfg->ambient_degc);
    const pi_cfg_t pc = {
        .kp = cfg->kp_W_K, .ki = cfg->ki_W_K_s, .out_min = 0.0f, .out_max = cfg->heater_max_W};
    const float p_W = pi_update(&c->pi, &pc, c->ref_lag_degc - tc_degc, ff, dt_s);
    c->duty = ctrl_clampf(p_W / cfg->heater_max_W, 0.0f, 1.0f);
    return c->duty;
}
