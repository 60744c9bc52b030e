#include "vibmon.h"

#include "ctrl_util.h"

void vibmon_init(vibmon_t *v)
{
    *v = (vibmon_t){0};
}

static void open_window(vibmon_t *v, uint32_t count, float a, float b)
{
    v->a_max = v->a_min = a;
    v->b_max = v->b_min = b;
    v->a_sum = a;
    v->b_sum = b;
    v->n = 1.0f;
    v->win_start = count;
    v->win_s = 0.0f;
    v->win_open = true;
}

void vibmon_update(vibmon_t *v, const vibmon_cfg_t *cfg, uint32_t count, float probe_x_m,
                   float probe_y_m, float dt_s)
{
    if (!ctrl_finite(probe_x_m) || !ctrl_finite(probe_y_m) || !ctrl_finite(dt_s)) {
        ctrl_inc(&v->nonfinite);
        return;
    }
    const float a = probe_x_m / cfg->probe_height_m;
    const float b = probe_y_m / cfg->probe_height_m;
    if (!v->win_open) {
        open_window(v, count, a, b);
        return;
    }
    v->a_max = a > v->a_max ? a : v->a_max;
    v->a_min = a < v->a_min ? a : v->a_min;
    v->b_max = b > v->b_max ? b : v->b_max;
    v->b_min = b < v->b_min ? b : v->b_min;
    v->a_sum += a;
    v->b_sum += b;
    v->n += 1.0f;
    v->win_s += dt_s;
    const int32_t moved = (int32_t)(count - v->win_start);
    const float turned = (float)(moved < 0 ? -moved : moved);
    const bool full_rev = turned >= cfg->counts_per_rev;
    if (full_rev || v->win_s >= cfg->window_timeout_s) {
        v->amp_alpha_rad = 0.5f * (v->a_max - v->a_min);
        v->amp_beta_rad = 0.5f * (v->b_max - v->b_min);
        v->mean_alpha_rad = v->a_sum / v->n;
        v->mean_beta_rad = v->b_sum / v->n;
        if (full_rev) {
            ctrl_inc(&v->revs);
        }
        open_window(v, count, a, b);
    }
}
