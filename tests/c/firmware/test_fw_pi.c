/* Unit tests of firmware/core/pi: gains, limits, anti-windup, NaN rejection. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>

#include "unity.h"

#include "pi.h"

static const pi_cfg_t CFG = {.kp = 2.0f, .ki = 10.0f, .out_min = -5.0f, .out_max = 5.0f};

static void test_proportional_and_integral(void)
{
    pi_t pi = {0};
    pi_reset(&pi, 0.0f, 0.0f);
    /* first step: integrator advances before the output is formed */
    TEST_ASSERT_FLOAT_WITHIN(1e-6f, 0.2f + 0.01f, pi_update(&pi, &CFG, 0.1f, 0.0f, 0.01f));
    for (int i = 0; i < 99; ++i) {
        (void)pi_update(&pi, &CFG, 0.1f, 0.0f, 0.01f);
    }
    /* after 1 s of e = 0.1: I = 10 * 0.1 * 1 = 1.0 */
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 1.0f, pi.integ);
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 1.2f, pi.out);
    TEST_ASSERT_FALSE(pi.saturated);
    /* feed-forward adds directly */
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 2.5f, pi_update(&pi, &CFG, 0.0f, 1.5f, 0.01f));
}

static void test_clamps_output(void)
{
    pi_t pi = {0};
    pi_reset(&pi, 0.0f, 0.0f);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 5.0f, pi_update(&pi, &CFG, 100.0f, 0.0f, 0.001f));
    TEST_ASSERT_TRUE(pi.saturated);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, -5.0f, pi_update(&pi, &CFG, -100.0f, 0.0f, 0.001f));
}

static void test_anti_windup_recovers_at_once(void)
{
    pi_t pi = {0};
    pi_reset(&pi, 0.0f, 0.0f);
    /* 10 s saturated high: a plain integrator would reach 10 * 3 * 10 = 300 */
    for (int i = 0; i < 1000; ++i) {
        (void)pi_update(&pi, &CFG, 3.0f, 0.0f, 0.01f);
    }
    TEST_ASSERT_TRUE(pi.integ <= 5.0f);
    /* the error reverses: the output leaves the limit in the very next step */
    const float u = pi_update(&pi, &CFG, -1.0f, 0.0f, 0.01f);
    TEST_ASSERT_TRUE(u < 5.0f);
    /* integrating toward the inside is allowed while saturated */
    pi_reset(&pi, 0.0f, 0.0f);
    (void)pi_update(&pi, &CFG, 10.0f, 0.0f, 0.01f); /* saturated by P alone */
    const float i0 = pi.integ;
    (void)pi_update(&pi, &CFG, 10.0f, 0.0f, 0.01f);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, i0, pi.integ); /* held: would wind further */
}

static void test_integrator_bounded_by_span(void)
{
    /* with a large feed-forward the output is inside the limits while I grows; I stays
     * within the output span */
    pi_t pi = {0};
    pi_reset(&pi, 0.0f, 0.0f);
    for (int i = 0; i < 100000; ++i) {
        (void)pi_update(&pi, &CFG, 1.0f, -1000.0f, 0.01f);
    }
    TEST_ASSERT_TRUE(pi.integ <= 10.0f + 1e-6f);
}

static void test_nan_inf_rejected_output_held(void)
{
    pi_t pi = {0};
    pi_reset(&pi, 0.0f, 0.0f);
    const float u = pi_update(&pi, &CFG, 0.5f, 0.0f, 0.01f);
    const float integ = pi.integ;
    TEST_ASSERT_FLOAT_WITHIN(0.0f, u, pi_update(&pi, &CFG, NAN, 0.0f, 0.01f));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, u, pi_update(&pi, &CFG, INFINITY, 0.0f, 0.01f));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, u, pi_update(&pi, &CFG, 0.5f, NAN, 0.01f));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, u, pi_update(&pi, &CFG, 0.5f, 0.0f, NAN));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, u, pi_update(&pi, &CFG, 0.5f, 0.0f, 0.0f));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, u, pi_update(&pi, &CFG, 0.5f, 0.0f, -0.01f));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, integ, pi.integ);
    TEST_ASSERT_EQUAL_INT64(6, pi.rejected);
    TEST_ASSERT_TRUE(isfinite(pi_update(&pi, &CFG, 0.5f, 0.0f, 0.01f)));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_proportional_and_integral);
    RUN_TEST(test_clamps_output);
    RUN_TEST(test_anti_windup_recovers_at_once);
    RUN_TEST(test_integrator_bounded_by_span);
    RUN_TEST(test_nan_inf_rejected_output_held);
    return UNITY_END();
}
