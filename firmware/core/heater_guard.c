#include "heater_guard.h"

#include "ctrl_util.h"

static bool pos(float v)
{
    return ctrl_finite(v) && v > 0.0f;
}

static bool nonneg(float v)
{
    return ctrl_finite(v) && v >= 0.0f;
}

int heater_guard_cfg_check(const heater_guard_cfg_t *c)
{
    const bool ok = pos(c->model_C_J_K) && pos(c->model_G_W_K) && pos(c->heater_max_W) &&
                    ctrl_finite(c->ambient_degc) && nonneg(c->delay_s) && pos(c->tc_lag_s) &&
                    nonneg(c->corr_1_s) && pos(c->fail_K) && pos(c->stuck_K) && pos(c->xcheck_K) &&
                    nonneg(c->hold_s) && nonneg(c->settle_s);
    return ok ? 0 : -RIG_EINVAL;
}

void heater_guard_init(heater_guard_t *g)
{
    *g = (heater_guard_t){0};
}

static float held(float t, bool cond, float dt_s)
{
    return cond ? t + dt_s : 0.0f;
}

static bool over(float t, float hold_s)
{
    return t > 0.0f && t >= hold_s;
}

/* power that left the heater delay_s ago (the line holds one entry per sample) */
static float delayed(const heater_guard_ch_t *h, uint32_t pos, float delay_s, float dt_s)
{
    float n = delay_s / dt_s + 0.5f;
    n = ctrl_clampf(n, 0.0f, (float)(HEATER_GUARD_DELAY_MAX - 1));
    const uint32_t k = (uint32_t)n; /* samples back from the newest */
    return h->line_W[(pos + HEATER_GUARD_DELAY_MAX - 1u - k) % HEATER_GUARD_DELAY_MAX];
}

uint32_t heater_guard_step(heater_guard_t *g, const heater_guard_cfg_t *cfg,
                           const heater_guard_in_t *in, float dt_s)
{
    uint32_t c = 0u;
    if (!pos(dt_s)) {
        return g->causes;
    }
    const float inv_C = 1.0f / cfg->model_C_J_K;
    const float k_tc = ctrl_clampf(dt_s / cfg->tc_lag_s, 0.0f, 1.0f);
    const uint32_t wpos = g->line_pos;
    for (int i = 0; i < HEATER_GUARD_N; ++i) {
        heater_guard_ch_t *h = &g->ch[i];
        const float p = in->power_W[i];
        h->line_W[wpos] = ctrl_finite(p) ? ctrl_clampf(p, 0.0f, cfg->heater_max_W) : 0.0f;
        const float t = in->meas_degc[i];
        if (!in->valid[i] || !ctrl_finite(t)) {
            h->running = false;
            h->fail_t_s = 0.0f;
            h->stuck_t_s = 0.0f;
            continue;
        }
        if (!h->running) {
            h->air_degc = h->tc_degc = h->air0_degc = h->tc0_degc = t;
            h->settle_t_s = 0.0f;
            h->running = true;
        }
        const float pw = delayed(h, wpos + 1u, cfg->delay_s, dt_s);
        const float amb = cfg->ambient_degc, G = cfg->model_G_W_K;
        /* the judged model: corrected toward the measurement through its air state */
        /* predict both models to this sample (the thermocouple sees the period's mean air) */
        const float air_was = h->air_degc, air0_was = h->air0_degc;
        h->air_degc += dt_s * (pw - G * (h->air_degc - amb)) * inv_C;
        h->tc_degc += (0.5f * (air_was + h->air_degc) - h->tc_degc) * k_tc;
        h->air0_degc += dt_s * (pw - G * (h->air0_degc - amb)) * inv_C;
        h->tc0_degc += (0.5f * (air0_was + h->air0_degc) - h->tc0_degc) * k_tc;
        h->resid_K = h->tc_degc - t;
        h->resid0_K = h->tc0_degc - t;
        /* then correct the judged model's air toward the measurement */
        h->air_degc -= dt_s * cfg->corr_1_s * h->resid_K;
        h->settle_t_s += dt_s;
        const bool judged = h->settle_t_s >= cfg->settle_s;
        h->fail_t_s = held(h->fail_t_s, judged && h->resid_K > cfg->fail_K, dt_s);
        h->stuck_t_s = held(h->stuck_t_s, judged && h->resid_K < -cfg->stuck_K, dt_s);
        if (over(h->fail_t_s, cfg->hold_s)) {
            c |= i == 0 ? HEATER_GUARD_C_FAIL_A : HEATER_GUARD_C_FAIL_B;
        }
        if (over(h->stuck_t_s, cfg->hold_s)) {
            c |= i == 0 ? HEATER_GUARD_C_STUCK_A : HEATER_GUARD_C_STUCK_B;
        }
    }
    g->line_pos = (wpos + 1u) % HEATER_GUARD_DELAY_MAX;
    const heater_guard_ch_t *a = &g->ch[0], *b = &g->ch[1];
    const bool both = a->running && b->running && a->settle_t_s >= cfg->settle_s &&
                      b->settle_t_s >= cfg->settle_s;
    const float d = a->resid0_K - b->resid0_K;
    g->xcheck_t_s = held(g->xcheck_t_s, both && (d > cfg->xcheck_K || d < -cfg->xcheck_K), dt_s);
    if (over(g->xcheck_t_s, cfg->hold_s)) {
        c |= HEATER_GUARD_C_XCHECK;
    }
    g->causes = c;
    return c;
}
