#include "sensor_guard.h"

#include "ctrl_util.h"

static bool pos(float v)
{
    return ctrl_finite(v) && v > 0.0f;
}

int sensor_guard_cfg_check(const sensor_guard_cfg_t *c)
{
    const bool ok = pos(c->probe_range_m) && pos(c->probe_acc_max_m_s2) &&
                    pos(c->accel_range_m_s2) && pos(c->accel_mean_tau_s) &&
                    pos(c->accel_mean_max_m_s2) && pos(c->stuck_min_hz) && pos(c->stuck_s) &&
                    pos(c->range_s);
    return ok ? 0 : -RIG_EINVAL;
}

void sensor_guard_init(sensor_guard_t *g)
{
    *g = (sensor_guard_t){0};
}

static float absf(float v)
{
    return v < 0.0f ? -v : v;
}

/* One fresh sample v of a channel, dt_s after its previous one; true if implausible. A probe
 * has a jump limit (acc_max > 0), an accelerometer a mean (tau > 0). */
static bool channel(sensor_guard_ch_t *h, const sensor_guard_cfg_t *cfg, float v, float dt_s,
                    bool armed, float range, float acc_max, float tau)
{
    if (!ctrl_finite(v)) {
        h->n = 0u; /* the jump history restarts; INPUT_INVALID counts these */
        return false;
    }
    bool bad = false;
    if (h->n >= 2u && acc_max > 0.0f) {
        const float acc = 2.0f * ((v - h->last) / dt_s - (h->last - h->prev) / h->dt_last_s) /
                          (dt_s + h->dt_last_s);
        bad = absf(acc) > acc_max;
    }
    h->stuck_t_s = armed && h->n > 0u && v == h->last ? h->stuck_t_s + dt_s : 0.0f;
    h->range_t_s = absf(v) >= range ? h->range_t_s + dt_s : 0.0f;
    if (tau > 0.0f) {
        h->mean += ctrl_clampf(dt_s / tau, 0.0f, 1.0f) * (v - h->mean);
        bad = bad || absf(h->mean) > cfg->accel_mean_max_m_s2;
    }
    /* times are sums of dt: half a sample of slack against their rounding, for a condition
     * that holds (a first sample after a gap longer than twice range_s is no range end) */
    const float slack = 0.5f * dt_s;
    bad = bad || (h->stuck_t_s > 0.0f && h->stuck_t_s + slack >= cfg->stuck_s) ||
          (h->range_t_s > 0.0f && h->range_t_s + slack >= cfg->range_s);
    h->prev = h->last;
    h->last = v;
    h->dt_last_s = dt_s;
    h->n = h->n < 2u ? (uint8_t)(h->n + 1u) : 2u;
    return bad;
}

uint32_t sensor_guard_step(sensor_guard_t *g, const sensor_guard_cfg_t *cfg,
                           const sensor_guard_in_t *in, float dt_s)
{
    if (!pos(dt_s)) {
        return g->causes;
    }
    const bool armed = absf(in->speed_hz) >= cfg->stuck_min_hz;
    const bool fresh[2] = {in->probe_new, in->accel_new};
    uint32_t c = 0u;
    for (unsigned k = 0; k < 2u; ++k) { /* k = 0 probes, 1 accelerometers */
        const bool probe = k == 0u;
        g->dt_s[k] += dt_s;
        for (unsigned i = 0; i < 2u; ++i) {
            sensor_guard_ch_t *h = &g->ch[2u * k + i];
            if (fresh[k]) { /* between samples a channel keeps its verdict */
                h->bad = channel(h, cfg, probe ? in->probe_m[i] : in->accel_m_s2[i], g->dt_s[k],
                                 armed, probe ? cfg->probe_range_m : cfg->accel_range_m_s2,
                                 probe ? cfg->probe_acc_max_m_s2 : 0.0f,
                                 probe ? 0.0f : cfg->accel_mean_tau_s);
            }
            c |= h->bad ? (probe ? SENSOR_GUARD_C_PROBE : SENSOR_GUARD_C_ACCEL) : 0u;
        }
        g->dt_s[k] = fresh[k] ? 0.0f : g->dt_s[k];
    }
    g->causes = c;
    return c;
}
