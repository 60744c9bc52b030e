/* Unit tests of firmware/core/chamber: the normal reference shaping (8 s, +2/-1 K/s), the fast
 * mode used while the speed schedule drives the set-point (rate = (target - r) / tau within a
 * fraction of the heater authority on either side of the holding power), continuity when the
 * mode changes, the configuration check, NaN rejection, and closed-loop steps against a
 * first-order chamber with transport delay and thermocouple lag (the plant spec's). */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "unity.h"

#include "chamber.h"
#include "ctrl.h"

/* The controller's calibration, without the frozen-thermocouple check (the model plant
 * below has no noise, so its settled reading would freeze). */
static chamber_cfg_t cfg_default(void)
{
    ctrl_calib_t cal;
    ctrl_calib_default(&cal);
    cal.chamber.tc_frozen_s = 0.0f;
    return cal.chamber;
}

/* An enabled chamber whose reference sits at r0 (tc = r0 on the first step). */
static void start_at(chamber_t *c, const chamber_cfg_t *cfg, float r0, float target, bool fast)
{
    chamber_init(c);
    TEST_ASSERT_EQUAL_INT64(0, chamber_set(c, cfg, true, r0));
    (void)chamber_step(c, cfg, r0, false, false, 0.01f); /* off: reference = measurement */
    TEST_ASSERT_EQUAL_INT64(0, chamber_set(c, cfg, true, target));
    chamber_set_fast(c, fast);
}

/* Reference rate over one 10 ms step with the measurement held on the reference. */
static float rate_now(chamber_t *c, const chamber_cfg_t *cfg)
{
    const float r0 = c->ref_degc;
    (void)chamber_step(c, cfg, c->ref_lag_degc, false, true, 0.01f);
    return (c->ref_degc - r0) / 0.01f;
}

static void test_normal_shaping_is_unchanged(void)
{
    const chamber_cfg_t cfg = cfg_default();
    chamber_t c;
    start_at(&c, &cfg, 30.0f, 70.0f, false);
    TEST_ASSERT_FALSE(c.fast);
    TEST_ASSERT_FLOAT_WITHIN(1e-3f, 2.0f, rate_now(&c, &cfg)); /* 40 K / 8 s = 5 K/s, capped at 2 */
    start_at(&c, &cfg, 66.0f, 70.0f, false);
    TEST_ASSERT_FLOAT_WITHIN(1e-3f, 0.5f, rate_now(&c, &cfg)); /* 4 K / 8 s */
    start_at(&c, &cfg, 70.0f, 30.0f, false);
    TEST_ASSERT_FLOAT_WITHIN(1e-3f, -1.0f, rate_now(&c, &cfg)); /* -5 K/s capped at -1 */
}

static void test_fast_rise_uses_the_spare_heater_power(void)
{
    const chamber_cfg_t cfg = cfg_default();
    chamber_t c;
    /* far below the target: 0.8 * (450 - 5 * (30 - 25)) / 40 = 8.5 K/s */
    start_at(&c, &cfg, 30.0f, 70.0f, true);
    const float up30 = rate_now(&c, &cfg);
    TEST_ASSERT_FLOAT_WITHIN(2e-2f, 0.8f * (450.0f - 25.0f) / 40.0f, up30);
    /* hotter: less spare power, a slower rise; 0.8 * (450 - 225) / 40 = 4.5 K/s at 70 */
    start_at(&c, &cfg, 70.0f, 85.0f, true);
    TEST_ASSERT_FLOAT_WITHIN(2e-2f, 0.8f * (450.0f - 225.0f) / 40.0f, rate_now(&c, &cfg));
    /* near the target: (target - r) / tau */
    start_at(&c, &cfg, 69.0f, 70.0f, true);
    TEST_ASSERT_FLOAT_WITHIN(2e-2f, 1.0f / cfg.fast_tau_s, rate_now(&c, &cfg));
    /* the feed-forward asks at most the spare power: duty stays below 1 */
    start_at(&c, &cfg, 30.0f, 85.0f, true);
    const float duty = chamber_step(&c, &cfg, c.ref_lag_degc, false, true, 0.01f);
    TEST_ASSERT_TRUE(duty > 0.7f && duty < 1.0f);
}

static void test_fast_fall_is_bounded_by_free_cooling(void)
{
    chamber_cfg_t cfg = cfg_default();
    chamber_t c;
    /* 70 -> 30: free cooling from 70 degC is G (70 - 25) / C = 5.625 K/s */
    start_at(&c, &cfg, 70.0f, 30.0f, true);
    TEST_ASSERT_FLOAT_WITHIN(2e-2f, -cfg.fast_headroom_dn * 5.625f, rate_now(&c, &cfg));
    cfg.fast_headroom_dn = 0.5f;
    start_at(&c, &cfg, 70.0f, 30.0f, true);
    TEST_ASSERT_FLOAT_WITHIN(2e-2f, -0.5f * 5.625f, rate_now(&c, &cfg));
    /* the feed-forward never asks for cooling: at most the heater off */
    start_at(&c, &cfg, 70.0f, 30.0f, true);
    TEST_ASSERT_TRUE(chamber_step(&c, &cfg, c.ref_lag_degc, false, true, 0.01f) >= 0.0f);
    /* near the target the exponential (target - r) / tau */
    cfg = cfg_default();
    start_at(&c, &cfg, 30.5f, 30.0f, true);
    TEST_ASSERT_FLOAT_WITHIN(2e-2f, -0.5f / cfg.fast_tau_s, rate_now(&c, &cfg));
    /* at ambient there is no cooling at all: the reference holds */
    start_at(&c, &cfg, 25.0f, 20.0f, true);
    TEST_ASSERT_FLOAT_WITHIN(1e-6f, 0.0f, rate_now(&c, &cfg));
}

static void test_fast_reference_is_monotone_and_never_passes_the_target(void)
{
    chamber_cfg_t cfg = cfg_default();
    cfg.fast_tau_s = 0.004f; /* shorter than a step: the overrun guard has to act */
    chamber_t c;
    start_at(&c, &cfg, 69.99f, 70.0f, true); /* 2.5 K/s, below the power limit */
    (void)chamber_step(&c, &cfg, 69.99f, false, true, 0.01f);
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, 70.0f, c.ref_degc);
    start_at(&c, &cfg, 60.01f, 60.0f, true);
    (void)chamber_step(&c, &cfg, 60.01f, false, true, 0.01f);
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, 60.0f, c.ref_degc);
    cfg = cfg_default();
    start_at(&c, &cfg, 30.0f, 70.0f, true);
    float prev = c.ref_degc;
    for (int i = 0; i < 3000; ++i) {
        (void)chamber_step(&c, &cfg, c.ref_lag_degc, false, true, 0.01f);
        TEST_ASSERT_TRUE(c.ref_degc >= prev && c.ref_degc <= 70.0f);
        prev = c.ref_degc;
    }
    TEST_ASSERT_FLOAT_WITHIN(1e-3f, 70.0f, c.ref_degc);
}

static void test_mode_change_keeps_the_reference(void)
{
    const chamber_cfg_t cfg = cfg_default();
    chamber_t c;
    start_at(&c, &cfg, 30.0f, 70.0f, true);
    for (int i = 0; i < 100; ++i) {
        (void)chamber_step(&c, &cfg, c.ref_lag_degc, false, true, 0.01f);
    }
    const float r = c.ref_degc;
    TEST_ASSERT_TRUE(r > 35.0f && r < 45.0f); /* ~8 K/s for 1 s */
    chamber_set_fast(&c, false);
    (void)chamber_step(&c, &cfg, c.ref_lag_degc, false, true, 0.01f);
    TEST_ASSERT_FLOAT_WITHIN(1e-3f, r + 0.02f, c.ref_degc); /* continues at the normal 2 K/s */
    /* a host set-point keeps the mode the controller chose; chamber_init clears it */
    chamber_set_fast(&c, true);
    TEST_ASSERT_EQUAL_INT64(0, chamber_set(&c, &cfg, true, 50.0f));
    TEST_ASSERT_TRUE(c.fast);
    chamber_init(&c);
    TEST_ASSERT_FALSE(c.fast);
}

static void test_cfg_check_and_nan(void)
{
    chamber_cfg_t cfg = cfg_default();
    TEST_ASSERT_EQUAL_INT64(0, chamber_cfg_check_fast(&cfg));
    const float bad_tau[] = {0.0f, -1.0f, NAN, INFINITY};
    for (size_t i = 0; i < sizeof bad_tau / sizeof bad_tau[0]; ++i) {
        cfg = cfg_default();
        cfg.fast_tau_s = bad_tau[i];
        TEST_ASSERT_EQUAL_INT64(-RIG_EINVAL, chamber_cfg_check_fast(&cfg));
    }
    const float bad_frac[] = {0.0f, -0.1f, 1.01f, NAN};
    for (size_t i = 0; i < sizeof bad_frac / sizeof bad_frac[0]; ++i) {
        cfg = cfg_default();
        cfg.fast_headroom_up = bad_frac[i];
        TEST_ASSERT_EQUAL_INT64(-RIG_EINVAL, chamber_cfg_check_fast(&cfg));
        cfg = cfg_default();
        cfg.fast_headroom_dn = bad_frac[i];
        TEST_ASSERT_EQUAL_INT64(-RIG_EINVAL, chamber_cfg_check_fast(&cfg));
    }
    cfg = cfg_default();
    cfg.model_C_J_K = 0.0f;
    TEST_ASSERT_EQUAL_INT64(-RIG_EINVAL, chamber_cfg_check_fast(&cfg));
    cfg = cfg_default();
    cfg.model_G_W_K = NAN;
    TEST_ASSERT_EQUAL_INT64(-RIG_EINVAL, chamber_cfg_check_fast(&cfg));
    /* the controller's calibration check includes it */
    ctrl_calib_t cal;
    ctrl_calib_default(&cal);
    TEST_ASSERT_EQUAL_INT64(0, ctrl_calib_check(&cal));
    cal.chamber.fast_headroom_up = 2.0f;
    TEST_ASSERT_EQUAL_INT64(-RIG_EINVAL, ctrl_calib_check(&cal));
    /* NaN set-point refused, NaN measurement holds the duty, in fast mode as in normal */
    cfg = cfg_default();
    chamber_t c;
    start_at(&c, &cfg, 30.0f, 70.0f, true);
    TEST_ASSERT_EQUAL_INT64(-RIG_ERANGE, chamber_set(&c, &cfg, true, NAN));
    TEST_ASSERT_EQUAL_INT64(1, c.rejected_sp);
    const float d = chamber_step(&c, &cfg, 30.0f, false, true, 0.01f);
    const float r = c.ref_degc;
    TEST_ASSERT_FLOAT_WITHIN(0.0f, d, chamber_step(&c, &cfg, NAN, false, true, 0.01f));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, r, c.ref_degc);
    TEST_ASSERT_EQUAL_INT64(1, c.nonfinite);
}

/* ---- closed loop: C dT/dt = P(t - 0.3 s) - G (T - 25), thermocouple lag 0.4 s ---- */

#define DELAY_N 30 /* 0.3 s at 10 ms */

typedef struct {
    double air, tc;
    double line[DELAY_N];
    int pos;
} chamber_plant_t;

static void plant_init(chamber_plant_t *p, double t0)
{
    memset(p, 0, sizeof *p);
    p->air = p->tc = t0;
    for (int i = 0; i < DELAY_N; ++i) {
        p->line[i] = 5.0 * (t0 - 25.0);
    }
}

static void plant_step(chamber_plant_t *p, double duty, double c_j_k, double g_w_k)
{
    const double h = 0.01;
    const double p_in = p->line[p->pos];
    p->line[p->pos] = 450.0 * duty;
    p->pos = (p->pos + 1) % DELAY_N;
    p->air += h * (p_in - g_w_k * (p->air - 25.0)) / c_j_k;
    p->tc += h * (p->air - p->tc) / 0.4;
}

typedef struct {
    double overshoot, undershoot, in_band_s, t_reach_s;
} step_result_t;

/* Step from t0 to t1 in fast mode, 120 s; the plant's C and G may differ from the model's. */
static step_result_t fast_step(double t0, double t1, double c_j_k, double g_w_k)
{
    const chamber_cfg_t cfg = cfg_default();
    chamber_t c;
    chamber_plant_t p;
    plant_init(&p, t0);
    start_at(&c, &cfg, (float)t0, (float)t0, true);
    for (int i = 0; i < 3000; ++i) { /* settle at t0 */
        plant_step(&p, (double)chamber_step(&c, &cfg, (float)p.tc, false, true, 0.01f), c_j_k,
                   g_w_k);
    }
    TEST_ASSERT_EQUAL_INT64(0, chamber_set(&c, &cfg, true, (float)t1));
    step_result_t r = {.overshoot = -1e9, .undershoot = -1e9, .t_reach_s = -1.0};
    for (int i = 0; i < 12000; ++i) {
        plant_step(&p, (double)chamber_step(&c, &cfg, (float)p.tc, false, true, 0.01f), c_j_k,
                   g_w_k);
        const double e = p.air - t1;
        const double dir = t1 > t0 ? 1.0 : -1.0;
        r.overshoot = fmax(r.overshoot, dir * e);
        r.undershoot = fmax(r.undershoot, -dir * e - fabs(t1 - t0));
        if (fabs(e) > 0.3) {
            r.in_band_s = 0.01 * (i + 1);
        }
        if (r.t_reach_s < 0.0 && dir * e > -0.3) {
            r.t_reach_s = 0.01 * (i + 1);
        }
    }
    return r;
}

static void test_fast_steps_in_closed_loop(void)
{
    /* nominal plant: 30 -> 70 in about 9 s without overshoot (the normal shaping: 44 s) */
    step_result_t up = fast_step(30.0, 70.0, 40.0, 5.0);
    TEST_ASSERT_TRUE(up.overshoot <= 0.3);
    TEST_ASSERT_TRUE(up.in_band_s < 15.0);
    step_result_t dn = fast_step(70.0, 30.0, 40.0, 5.0);
    TEST_ASSERT_TRUE(dn.overshoot <= 0.3); /* never below 29.7 */
    TEST_ASSERT_TRUE(dn.in_band_s < 25.0);
    TEST_ASSERT_TRUE(dn.undershoot <= 0.3); /* no initial kick upward */
    /* a plant 10 % off the model in C or G: still no more than 1 K past the target */
    const double cs[] = {36.0, 44.0, 40.0, 40.0, 36.0, 44.0};
    const double gs[] = {5.0, 5.0, 4.5, 5.5, 5.5, 4.5};
    for (size_t i = 0; i < 6; ++i) {
        up = fast_step(30.0, 70.0, cs[i], gs[i]);
        dn = fast_step(70.0, 30.0, cs[i], gs[i]);
        TEST_ASSERT_TRUE(up.overshoot <= 1.0);
        TEST_ASSERT_TRUE(dn.overshoot <= 1.0);
        TEST_ASSERT_TRUE(up.in_band_s < 90.0 && dn.in_band_s < 90.0);
    }
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_normal_shaping_is_unchanged);
    RUN_TEST(test_fast_rise_uses_the_spare_heater_power);
    RUN_TEST(test_fast_fall_is_bounded_by_free_cooling);
    RUN_TEST(test_fast_reference_is_monotone_and_never_passes_the_target);
    RUN_TEST(test_mode_change_keeps_the_reference);
    RUN_TEST(test_cfg_check_and_nan);
    RUN_TEST(test_fast_steps_in_closed_loop);
    return UNITY_END();
}
