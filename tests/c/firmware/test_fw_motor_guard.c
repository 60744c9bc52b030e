/* Unit tests of firmware/core/motor_guard: back-EMF speed, plausibility, following error,
 * back-EMF over-speed, overcurrent, I2T, load torque, the current-limit voltage window. The motor
 * is a DC motor model (the plant's drive parameters) integrated here at 0.1 ms. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>

#include "unity.h"

#include "motor_guard.h"

#define TWO_PI 6.28318531f

static const motor_guard_cfg_t CFG = {
    .R_ohm = 2.0f,
    .L_H = 1.0e-3f,
    .ke_V_s_rad = 0.045f,
    .emf_tau_s = 0.005f,
    .plaus_hz = 0.5f,
    .plaus_s = 0.005f,
    .follow_hz = 1.0f,
    .follow_s = 0.02f,
    .overspeed_emf_hz = 24.6f,
    .overcurrent_A = 2.7f,
    .overcurrent_s = 0.01f,
    .ilimit_A = 2.5f,
    .i2t_rated_A = 1.5f,
    .i2t_tau_s = 10.0f,
    .kt_N_m_A = 0.045f,
    .J_kg_m2 = 406e-6f,
    .b_N_m_s = 2e-5f,
    .Tc_N_m = 3e-3f,
    .w0_rad_s = 1.0f,
    .load_tau_s = 0.02f,
    .load_excess_N_m = 0.025f,
    .load_s = 0.01f,
};

/* DC motor: L di/dt = V - R i - ke w, J dw/dt = kt i - b w - Tc w / (|w| + 1) - load */
typedef struct {
    float i_A, w_rad_s;
    bool stalled;
    float load_N_m; /* extra load against the motion */
} motor_t;

static void motor_ms(motor_t *m, float v_V)
{
    for (int k = 0; k < 10; ++k) {
        const float dt = 1.0e-4f;
        const float di = (v_V - 2.0f * m->i_A - 0.045f * m->w_rad_s) / 1.0e-3f;
        const float aw = m->w_rad_s < 0.0f ? -m->w_rad_s : m->w_rad_s;
        const float dw = (0.045f * m->i_A - 2e-5f * m->w_rad_s - 3e-3f * m->w_rad_s / (aw + 1.0f) -
                          (m->w_rad_s < 0.0f ? -m->load_N_m : m->load_N_m)) /
                         406e-6f;
        m->i_A += dt * di;
        m->w_rad_s = m->stalled ? 0.0f : m->w_rad_s + dt * dw;
    }
}

static float hz(const motor_t *m)
{
    return m->w_rad_s / TWO_PI;
}

/* one period: V applied, then the guard sees the current at its end */
static uint32_t step(motor_guard_t *g, motor_t *m, float v_V, float enc_hz, float ref_hz,
                     bool limited)
{
    motor_ms(m, v_V);
    const motor_guard_in_t in = {.current_A = m->i_A,
                                 .current_new = true,
                                 .v_prev_V = v_V,
                                 .drive_prev = true,
                                 .speed_hz = enc_hz,
                                 .ref_hz = ref_hz,
                                 .limited = limited};
    return motor_guard_step(g, &CFG, &in, 0.001f);
}

void setUp(void) {}
void tearDown(void) {}

static void test_emf_speed_follows_a_sound_motor_without_a_cause(void)
{
    motor_guard_t g;
    motor_guard_init(&g);
    motor_t m = {0};
    float worst = 0.0f;
    for (int k = 0; k < 3000; ++k) {
        const float v = k < 1000 ? 2.0f : (k < 2000 ? 5.0f : 1.0f); /* steps: transients */
        TEST_ASSERT_EQUAL_UINT32(0u, step(&g, &m, v, hz(&m), hz(&m), false));
        if (k % 1000 > 600) { /* accelerating less than 6 Hz/s: the 5 ms low-pass lags < 0.03 Hz */
            const float e = fabsf(g.emf_hz - hz(&m));
            worst = e > worst ? e : worst;
        }
    }
    TEST_ASSERT_TRUE(g.emf_valid);
    TEST_ASSERT_FLOAT_WITHIN(0.05f, 0.0f, worst);
}

static void test_encoder_off_by_more_than_the_limit_is_implausible(void)
{
    motor_guard_t g;
    motor_guard_init(&g);
    motor_t m = {0};
    for (int k = 0; k < 2000; ++k) {
        (void)step(&g, &m, 3.0f, hz(&m), hz(&m), false);
    }
    /* 0.3 Hz off: within the limit, never a cause */
    for (int k = 0; k < 200; ++k) {
        TEST_ASSERT_EQUAL_UINT32(0u, step(&g, &m, 3.0f, hz(&m) - 0.3f, hz(&m), false));
    }
    /* the encoder freezes (speed estimate 0): present after plaus_s, not before */
    int first = -1;
    for (int k = 0; k < 20 && first < 0; ++k) {
        if (step(&g, &m, 3.0f, 0.0f, hz(&m), false) & MOTOR_GUARD_C_SPEED_PLAUS) {
            first = k;
        }
    }
    TEST_ASSERT_EQUAL_INT(4, first); /* 5 periods of 1 ms: 0.005 s */
}

static void test_drive_off_judges_no_speed(void)
{
    motor_guard_t g;
    motor_guard_init(&g);
    float lo, hi;
    motor_guard_v_window(&g, &CFG, 12.0f, &lo, &hi); /* no current measured: no window */
    TEST_ASSERT_TRUE(isinf(lo) && lo < 0.0f && isinf(hi) && hi > 0.0f);
    for (int k = 0; k < 100; ++k) {
        const motor_guard_in_t in = {.current_A = 0.0f,
                                     .current_new = true,
                                     .v_prev_V = 0.0f,
                                     .drive_prev = false,
                                     .speed_hz = 12.0f, /* coasting: 0 V, 0 A says nothing */
                                     .ref_hz = 0.0f,
                                     .limited = true};
        TEST_ASSERT_EQUAL_UINT32(0u, motor_guard_step(&g, &CFG, &in, 0.001f));
    }
    TEST_ASSERT_FALSE(g.emf_valid);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 12.0f, g.emf_hz);
    motor_guard_v_window(&g, &CFG, 12.0f, &lo, &hi); /* centred on ke w_enc */
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 0.045f * TWO_PI * 12.0f - 5.0f, lo);
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 0.045f * TWO_PI * 12.0f + 5.0f, hi);
}

static void test_following_error_needs_the_output_limit(void)
{
    motor_guard_t g;
    motor_guard_init(&g);
    motor_t m = {.stalled = true}; /* jammed shaft */
    /* not limited: a large error alone is no FOLLOWING */
    for (int k = 0; k < 100; ++k) {
        TEST_ASSERT_EQUAL_UINT32(0u,
                                 step(&g, &m, 1.0f, 0.0f, 5.0f, false) & MOTOR_GUARD_C_FOLLOWING);
    }
    int first = -1;
    for (int k = 0; k < 40 && first < 0; ++k) {
        if (step(&g, &m, 1.0f, 0.0f, 5.0f, true) & MOTOR_GUARD_C_FOLLOWING) {
            first = k;
        }
    }
    TEST_ASSERT_EQUAL_INT(19, first); /* 20 periods: 0.02 s */
    /* the error back within the limit ends it at once */
    TEST_ASSERT_EQUAL_UINT32(0u, step(&g, &m, 1.0f, 4.5f, 5.0f, true) & MOTOR_GUARD_C_FOLLOWING);
}

static void test_back_emf_overspeed_without_the_encoder(void)
{
    motor_guard_t g;
    motor_guard_init(&g);
    motor_t m = {0};
    uint32_t c = 0u;
    /* 7.5 V on a free motor: it runs toward ~26.5 Hz; the encoder claims 10 Hz throughout,
     * so SPEED_PLAUS comes too, but the over-speed needs no encoder */
    int k = 0;
    for (; k < 5000 && !(c & MOTOR_GUARD_C_OVERSPEED_EMF); ++k) {
        c = step(&g, &m, 7.5f, 10.0f, 10.0f, false);
    }
    TEST_ASSERT_TRUE(c & MOTOR_GUARD_C_OVERSPEED_EMF);
    TEST_ASSERT_FLOAT_WITHIN(0.1f, 24.6f, hz(&m));
}

static void test_overcurrent_after_its_time(void)
{
    motor_guard_t g;
    motor_guard_init(&g);
    motor_guard_in_t in = {.current_A = -2.8f, .current_new = true, .drive_prev = false};
    for (int k = 0; k < 9; ++k) {
        TEST_ASSERT_EQUAL_UINT32(0u, motor_guard_step(&g, &CFG, &in, 0.001f) &
                                         MOTOR_GUARD_C_OVERCURRENT);
    }
    TEST_ASSERT_TRUE(motor_guard_step(&g, &CFG, &in, 0.001f) & MOTOR_GUARD_C_OVERCURRENT);
    in.current_A = 2.6f;
    TEST_ASSERT_EQUAL_UINT32(0u,
                             motor_guard_step(&g, &CFG, &in, 0.001f) & MOTOR_GUARD_C_OVERCURRENT);
}

static void test_i2t_trips_at_the_model_time_and_stays_until_cooled(void)
{
    motor_guard_t g;
    motor_guard_init(&g);
    motor_guard_in_t in = {.current_A = 2.0f, .current_new = true};
    int k = 0;
    while (!(motor_guard_step(&g, &CFG, &in, 0.001f) & MOTOR_GUARD_C_I2T) && k < 20000) {
        ++k;
    }
    /* th = 4 (1 - exp(-t / 10 s)) reaches 1.5^2 at t = 10 ln(4 / 1.75) = 8.27 s */
    TEST_ASSERT_INT_WITHIN(60, 8267, k);
    in.current_A = 0.0f;
    int cool = 0;
    while (motor_guard_step(&g, &CFG, &in, 0.001f) & MOTOR_GUARD_C_I2T) {
        ++cool;
    }
    TEST_ASSERT_TRUE(cool < 5);
    /* below the rating it never trips */
    motor_guard_init(&g);
    in.current_A = 1.45f;
    for (k = 0; k < 60000; ++k) {
        TEST_ASSERT_EQUAL_UINT32(0u, motor_guard_step(&g, &CFG, &in, 0.001f));
    }
}

static void test_current_window_holds_a_stalled_motor_at_the_limit(void)
{
    motor_guard_t g;
    motor_guard_init(&g);
    motor_t m = {.stalled = true};
    float v = 0.0f, i_max = 0.0f;
    for (int k = 0; k < 500; ++k) {
        TEST_ASSERT_EQUAL_UINT32(0u, step(&g, &m, v, 0.0f, 0.0f, true) & MOTOR_GUARD_C_OVERCURRENT);
        float lo, hi;
        motor_guard_v_window(&g, &CFG, 0.0f, &lo, &hi);
        v = 24.0f < hi ? 24.0f : hi; /* the speed loop asks for the full supply */
        v = v > lo ? v : lo;
        i_max = m.i_A > i_max ? m.i_A : i_max;
    }
    TEST_ASSERT_FLOAT_WITHIN(0.02f, 2.5f, m.i_A); /* settles at the limit */
    TEST_ASSERT_TRUE(i_max < 2.75f);              /* one 1 ms overshoot of < 10 %, never a trip */
}

static void test_nonfinite_current_is_ignored_and_counted(void)
{
    motor_guard_t g;
    motor_guard_init(&g);
    motor_guard_in_t in = {.current_A = NAN, .current_new = true, .drive_prev = true};
    TEST_ASSERT_EQUAL_UINT32(0u, motor_guard_step(&g, &CFG, &in, 0.001f));
    TEST_ASSERT_FALSE(g.have_i);
    TEST_ASSERT_EQUAL_UINT32(1u, g.nonfinite);
    in.current_A = 0.5f;
    (void)motor_guard_step(&g, &CFG, &in, 0.001f);
    in.current_A = INFINITY;
    (void)motor_guard_step(&g, &CFG, &in, 0.001f);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.5f, g.i_A);
    TEST_ASSERT_EQUAL_UINT32(2u, g.nonfinite);
}

/* speed loop of the test: V = ke w_ref + 1.5 V/Hz (f_ref - f) */
static float loop_v(const motor_t *m, float ref_hz)
{
    return 0.045f * TWO_PI * ref_hz + 1.5f * (ref_hz - hz(m));
}

static void test_load_torque_estimate_sees_an_extra_load_and_no_sound_transient(void)
{
    motor_guard_t g;
    motor_guard_init(&g);
    motor_t m = {0};
    float worst = 0.0f;
    /* sound: ramps at 10 Hz/s (the host's limit) up to 12 Hz, steady, down to 6 Hz */
    for (int k = 0; k < 4000; ++k) {
        const float t = 0.001f * (float)k;
        const float ref =
            t < 1.2f ? 10.0f * t : (t < 2.5f ? 12.0f : fmaxf(6.0f, 12.0f - 10.0f * (t - 2.5f)));
        TEST_ASSERT_EQUAL_UINT32(0u, step(&g, &m, loop_v(&m, ref), hz(&m), ref, false) &
                                         MOTOR_GUARD_C_LOAD);
        worst = fmaxf(worst, fabsf(g.load_N_m));
    }
    TEST_ASSERT_TRUE(worst < 0.5f * CFG.load_excess_N_m);
    /* 0.05 N m extra load at 6 Hz: LOAD within 40 ms, the estimate settles on the load */
    m.load_N_m = 0.05f;
    int first = -1;
    for (int k = 0; k < 300; ++k) {
        const uint32_t c = step(&g, &m, loop_v(&m, 6.0f), hz(&m), 6.0f, false);
        if (first < 0 && (c & MOTOR_GUARD_C_LOAD)) {
            first = k;
        }
    }
    TEST_ASSERT_TRUE(first >= 10 && first < 40);
    TEST_ASSERT_FLOAT_WITHIN(0.005f, 0.05f, g.load_N_m);
    /* a load below the limit is no cause */
    motor_guard_init(&g);
    m.load_N_m = 0.02f;
    for (int k = 0; k < 500; ++k) {
        TEST_ASSERT_EQUAL_UINT32(0u, step(&g, &m, loop_v(&m, 6.0f), hz(&m), 6.0f, false) &
                                         MOTOR_GUARD_C_LOAD);
    }
    /* drive off: no estimate, no cause */
    m.load_N_m = 0.05f;
    motor_guard_in_t in = {.current_A = 0.0f, .current_new = true, .drive_prev = false};
    for (int k = 0; k < 100; ++k) {
        in.speed_hz = hz(&m);
        motor_ms(&m, 0.0f);
        TEST_ASSERT_EQUAL_UINT32(0u, motor_guard_step(&g, &CFG, &in, 0.001f) & MOTOR_GUARD_C_LOAD);
    }
    TEST_ASSERT_TRUE(g.load_N_m == 0.0f);
}

static void test_cfg_check(void)
{
    TEST_ASSERT_EQUAL_INT(0, motor_guard_cfg_check(&CFG));
    motor_guard_cfg_t c = CFG;
    c.ilimit_A = 2.7f; /* the limit must lie below the trip */
    TEST_ASSERT_EQUAL_INT(-RIG_EINVAL, motor_guard_cfg_check(&c));
    c = CFG;
    c.emf_tau_s = NAN;
    TEST_ASSERT_EQUAL_INT(-RIG_EINVAL, motor_guard_cfg_check(&c));
    c = CFG;
    c.L_H = 0.0f;
    TEST_ASSERT_EQUAL_INT(0, motor_guard_cfg_check(&c));
    c.i2t_tau_s = 0.0f;
    TEST_ASSERT_EQUAL_INT(-RIG_EINVAL, motor_guard_cfg_check(&c));
    c = CFG;
    c.load_excess_N_m = 0.0f;
    TEST_ASSERT_EQUAL_INT(-RIG_EINVAL, motor_guard_cfg_check(&c));
    c = CFG;
    c.J_kg_m2 = -1e-6f;
    TEST_ASSERT_EQUAL_INT(-RIG_EINVAL, motor_guard_cfg_check(&c));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_emf_speed_follows_a_sound_motor_without_a_cause);
    RUN_TEST(test_encoder_off_by_more_than_the_limit_is_implausible);
    RUN_TEST(test_drive_off_judges_no_speed);
    RUN_TEST(test_following_error_needs_the_output_limit);
    RUN_TEST(test_back_emf_overspeed_without_the_encoder);
    RUN_TEST(test_overcurrent_after_its_time);
    RUN_TEST(test_i2t_trips_at_the_model_time_and_stays_until_cooled);
    RUN_TEST(test_current_window_holds_a_stalled_motor_at_the_limit);
    RUN_TEST(test_nonfinite_current_is_ignored_and_counted);
    RUN_TEST(test_load_torque_estimate_sees_an_extra_load_and_no_sound_transient);
    RUN_TEST(test_cfg_check);
    return UNITY_END();
}
