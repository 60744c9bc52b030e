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
        return -RIG_ERANGE;
    }
    c->target_degc = target_degc;
    c->enabled = enable;
    return 0;
}

void chamber_set_fast(chamber_t *c, bool fast)
{
    c->fast = fast;
}

static bool fraction(float v)
{
    return ctrl_finite(v) && v > 0.0f && v <= 1.0f;
}

int chamber_cfg_check_fast(const chamber_cfg_t *cfg)
{
    const bool ok = ctrl_finite(cfg->fast_tau_s) && cfg->fast_tau_s > 0.0f &&
                    fraction(cfg->fast_headroom_up) && fraction(cfg->fast_headroom_dn) &&
                    ctrl_finite(cfg->model_C_J_K) && cfg->model_C_J_K > 0.0f &&
                    ctrl_finite(cfg->model_G_W_K) && cfg->model_G_W_K >= 0.0f;
    return ok ? 0 : -RIG_EINVAL;
}

/* Rate of the shaped reference [K/s] at r. */
static float ref_rate(const chamber_t *c, const chamber_cfg_t *cfg)
{
    const float e = c->target_degc - c->ref_degc;
    if (!c->fast) {
        return ctrl_clampf(e / cfg->ref_tau_s, -cfg->ref_rate_dn, cfg->ref_rate_up);
    }
    /* holding power at r, and the heater authority on either side of it */
    const float hold = cfg->model_G_W_K * (c->ref_degc - cfg->ambient_degc);
    float rdot = e / cfg->fast_tau_s;
    if (e > 0.0f) {
        const float cap = cfg->fast_headroom_up * (cfg->heater_max_W - hold) / cfg->model_C_J_K;
        rdot = rdot > cap ? cap : rdot;
        rdot = rdot < 0.0f ? 0.0f : rdot; /* no spare power: hold the reference */
    } else {
        const float cap = cfg->fast_headroom_dn * hold / cfg->model_C_J_K; /* free cooling */
        rdot = rdot < -cap ? -cap : rdot;
        rdot = rdot > 0.0f ? 0.0f : rdot; /* at or below ambient: hold */
    }
    return rdot;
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
    float rdot = ref_rate(c, cfg);
    const float r_new = c->ref_degc + rdot * dt_s;
    if (c->fast && (r_new - c->target_degc) * (c->ref_degc - c->target_degc) < 0.0f) {
        rdot = (c->target_degc - c->ref_degc) / dt_s; /* never past the target in a step */
        c->ref_degc = c->target_degc;
    } else {
        c->ref_degc = r_new;
    }
    const float a = dt_s / (cfg->meas_lag_s + dt_s);
    c->ref_lag_degc += a * (c->ref_degc - c->ref_lag_degc);
    const float ff = cfg->model_C_J_K * rdot + cfg->model_G_W_K * (c->ref_degc - cfg->ambient_degc);
    const pi_cfg_t pc = {
        .kp = cfg->kp_W_K, .ki = cfg->ki_W_K_s, .out_min = 0.0f, .out_max = cfg->heater_max_W};
    const float p_W = pi_update(&c->pi, &pc, c->ref_lag_degc - tc_degc, ff, dt_s);
    c->duty = ctrl_clampf(p_W / cfg->heater_max_W, 0.0f, 1.0f);
    return c->duty;
}
