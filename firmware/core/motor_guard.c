#include "motor_guard.h"

#include "ctrl_util.h"

#define TWO_PI 6.28318531f

/* every value finite and > 0 (strict) or >= 0 */
static bool all_above(const float *v, unsigned n, bool strict)
{
    bool ok = true;
    for (unsigned k = 0; k < n; ++k) {
        ok = ok && ctrl_finite(v[k]) && (strict ? v[k] > 0.0f : v[k] >= 0.0f);
    }
    return ok;
}

int motor_guard_cfg_check(const motor_guard_cfg_t *c)
{
    const float positive[] = {c->R_ohm,       c->ke_V_s_rad,       c->emf_tau_s,     c->plaus_hz,
                              c->follow_hz,   c->overspeed_emf_hz, c->overcurrent_A, c->ilimit_A,
                              c->i2t_rated_A, c->i2t_tau_s,        c->kt_N_m_A,      c->w0_rad_s,
                              c->load_tau_s,  c->load_excess_N_m};
    const float nonneg[] = {c->L_H,     c->plaus_s, c->follow_s, c->overcurrent_s,
                            c->J_kg_m2, c->b_N_m_s, c->Tc_N_m,   c->load_s};
    const bool ok = all_above(positive, sizeof positive / sizeof positive[0], true) &&
                    all_above(nonneg, sizeof nonneg / sizeof nonneg[0], false) &&
                    c->ilimit_A < c->overcurrent_A;
    return ok ? 0 : -RIG_EINVAL;
}

void motor_guard_init(motor_guard_t *g)
{
    *g = (motor_guard_t){.w_rad_s = NAN}; /* no speed yet: no dw/dt from the first step */
}

static float absf(float v)
{
    return v < 0.0f ? -v : v;
}

/* time a condition has held: grows by dt while true, 0 otherwise */
static float held(float t, bool cond, float dt_s)
{
    return cond ? t + dt_s : 0.0f;
}

uint32_t motor_guard_step(motor_guard_t *g, const motor_guard_cfg_t *cfg,
                          const motor_guard_in_t *in, float dt_s)
{
    float i_prev = g->i_A;
    if (in->current_new) {
        if (ctrl_finite(in->current_A)) {
            if (!g->have_i) {
                i_prev = in->current_A; /* no di/dt from a first sample */
            }
            g->i_A = in->current_A;
            g->have_i = true;
        } else {
            ctrl_inc(&g->nonfinite);
        }
    }
    const float enc_hz = ctrl_finite(in->speed_hz) ? in->speed_hz : 0.0f;
    const float i = g->i_A;

    /* back-EMF speed: a measurement only for a period the bridge drove the winding */
    g->emf_valid = g->have_i && in->drive_prev && ctrl_finite(in->v_prev_V);
    if (g->emf_valid) {
        /* the period's mean: V_prev held, R times the mean current (trapezoid of the two
         * samples), L times the current's change over the period */
        g->emf_V = in->v_prev_V - cfg->R_ohm * 0.5f * (i + i_prev) - cfg->L_H * (i - i_prev) / dt_s;
        g->hold_V = in->v_prev_V - cfg->R_ohm * i;
        const float f = g->emf_V / (TWO_PI * cfg->ke_V_s_rad);
        g->emf_hz += (f - g->emf_hz) * ctrl_clampf(dt_s / cfg->emf_tau_s, 0.0f, 1.0f);
    } else {
        g->emf_V = TWO_PI * cfg->ke_V_s_rad * enc_hz;
        g->hold_V = g->emf_V;
        g->emf_hz = enc_hz;
    }

    uint32_t c = 0u;
    g->plaus_t_s =
        held(g->plaus_t_s, g->emf_valid && absf(g->emf_hz - enc_hz) > cfg->plaus_hz, dt_s);
    if (g->emf_valid && g->plaus_t_s >= cfg->plaus_s && g->plaus_t_s > 0.0f) {
        c |= MOTOR_GUARD_C_SPEED_PLAUS;
    }
    const float ref = ctrl_finite(in->ref_hz) ? in->ref_hz : 0.0f;
    g->follow_t_s = held(
        g->follow_t_s, in->drive_prev && in->limited && absf(ref - enc_hz) > cfg->follow_hz, dt_s);
    if (g->follow_t_s >= cfg->follow_s && g->follow_t_s > 0.0f) {
        c |= MOTOR_GUARD_C_FOLLOWING;
    }
    if (g->emf_valid && absf(g->emf_hz) > cfg->overspeed_emf_hz) {
        c |= MOTOR_GUARD_C_OVERSPEED_EMF;
    }
    if (g->have_i) {
        g->oc_t_s = held(g->oc_t_s, absf(i) > cfg->overcurrent_A, dt_s);
        if (g->oc_t_s >= cfg->overcurrent_s && g->oc_t_s > 0.0f) {
            c |= MOTOR_GUARD_C_OVERCURRENT;
        }
        g->i2t_A2 += (i * i - g->i2t_A2) * ctrl_clampf(dt_s / cfg->i2t_tau_s, 0.0f, 1.0f);
        if (g->i2t_A2 > cfg->i2t_rated_A * cfg->i2t_rated_A) {
            c |= MOTOR_GUARD_C_I2T;
        }
    }
    /* load torque: the drive's torque less the nominal drag and J dw/dt, low-passed */
    const float w = TWO_PI * enc_hz;
    if (g->emf_valid) {
        const float drag = cfg->b_N_m_s * w + cfg->Tc_N_m * w / (absf(w) + cfg->w0_rad_s);
        const float w_prev = ctrl_finite(g->w_rad_s) ? g->w_rad_s : w;
        const float t = cfg->kt_N_m_A * i - cfg->J_kg_m2 * (w - w_prev) / dt_s - drag;
        g->load_N_m += (t - g->load_N_m) * ctrl_clampf(dt_s / cfg->load_tau_s, 0.0f, 1.0f);
    } else {
        g->load_N_m = 0.0f;
    }
    g->w_rad_s = w;
    g->load_t_s = held(g->load_t_s, absf(g->load_N_m) > cfg->load_excess_N_m, dt_s);
    if (g->load_t_s >= cfg->load_s && g->load_t_s > 0.0f) {
        c |= MOTOR_GUARD_C_LOAD;
    }
    g->causes = c;
    return c;
}

void motor_guard_v_window(const motor_guard_t *g, const motor_guard_cfg_t *cfg, float speed_hz,
                          float *v_lo_V, float *v_hi_V)
{
    if (!g->have_i) { /* no current measurement: no firmware current limit */
        *v_lo_V = -INFINITY;
        *v_hi_V = INFINITY;
        return;
    }
    const float e = g->emf_valid
                        ? g->hold_V
                        : TWO_PI * cfg->ke_V_s_rad * (ctrl_finite(speed_hz) ? speed_hz : 0.0f);
    const float span = cfg->R_ohm * cfg->ilimit_A;
    *v_lo_V = e - span;
    *v_hi_V = e + span;
}
