#include "speed_est.h"

#include "ctrl_util.h"

void speed_est_reset(speed_est_t *s)
{
    const uint32_t resyncs = s->resyncs;
    const uint32_t rejected = s->rejected;
    *s = (speed_est_t){0};
    s->resyncs = resyncs;
    s->rejected = rejected;
}

static void normalise(speed_est_t *s)
{
    const float whole = floorf(s->pos_frac + 0.5f);
    if (whole != 0.0f) {
        s->pos_int += (uint32_t)(int32_t)whole;
        s->pos_frac -= whole;
    }
}

void speed_est_update(speed_est_t *s, const speed_est_cfg_t *cfg, uint32_t count, bool have_sample,
                      float dt_s)
{
    if (!ctrl_finite(dt_s) || dt_s <= 0.0f) {
        ctrl_inc(&s->rejected);
        return;
    }
    if (!s->init) {
        if (have_sample) {
            s->pos_int = count;
            s->pos_frac = 0.0f;
            s->vel_cps = 0.0f;
            s->acc_cps2 = 0.0f;
            s->init = true;
        }
        return;
    }
    s->pos_frac += (s->vel_cps + 0.5f * s->acc_cps2 * dt_s) * dt_s;
    s->vel_cps += s->acc_cps2 * dt_s;
    normalise(s);
    if (!have_sample) {
        return;
    }
    const float e = (float)(int32_t)(count - s->pos_int) - s->pos_frac;
    s->innov = e;
    if (e > cfg->resync_counts || e < -cfg->resync_counts) {
        ctrl_inc(&s->resyncs);
        s->init = false;
        speed_est_update(s, cfg, count, true, dt_s);
        return;
    }
    const float p = cfg->pole_rad_s;
    s->pos_frac += 3.0f * p * dt_s * e;
    s->vel_cps += 3.0f * p * p * dt_s * e;
    s->acc_cps2 += p * p * p * dt_s * e;
    normalise(s);
}

float speed_est_hz(const speed_est_t *s, const speed_est_cfg_t *cfg)
{
    return s->vel_cps / cfg->counts_per_rev;
}
