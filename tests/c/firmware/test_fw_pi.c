/* Unit tests of firmware/core/pi: gains, limits, anti-windup, NaN rejection. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "pi.h"

static const pi_cfg_t CFG = {.kp = 2.0f, .ki = 10.0f, .out_min = -5.0f, .out_max = 5.0f};

static void test_proportional_and_integral(void **state)
{
    (void)state;
    pi_t pi = {0};
    pi_reset(&pi, 0.0f, 0.0f);
    /* first step: integrator advances before the output is formed */
    assert_float_equal(pi_update(&pi, &CFG, 0.1f, 0.0f, 0.01f), 0.2f + 0.01f, 1e-6f);
    for (int i = 0; i < 99; ++i) {
        (void)pi_update(&pi, &CFG, 0.1f, 0.0f, 0.01f);
    }
    /* after 1 s of e = 0.1: I = 10 * 0.1 * 1 = 1.0 */
    assert_float_equal(pi.integ, 1.0f, 1e-4f);
    assert_float_equal(pi.out, 1.2f, 1e-4f);
    assert_false(pi.saturated);
    /* feed-forward adds directly */
    assert_float_equal(pi_update(&pi, &CFG, 0.0f, 1.5f, 0.01f), 2.5f, 1e-4f);
}

static void test_clamps_output(void **state)
{
    (void)state;
    pi_t pi = {0};
    pi_reset(&pi, 0.0f, 0.0f);
    assert_float_equal(pi_update(&pi, &CFG, 100.0f, 0.0f, 0.001f), 5.0f, 0.0f);
    assert_true(pi.saturated);
    assert_float_equal(pi_update(&pi, &CFG, -100.0f, 0.0f, 0.001f), -5.0f, 0.0f);
}

static void test_anti_windup_recovers_at_once(void **state)
{
    (void)state;
    pi_t pi = {0};
    pi_reset(&pi, 0.0f, 0.0f);
    /* 10 s saturated high: a plain integrator would reach 10 * 3 * 10 = 300 */
    for (int i = 0; i < 1000; ++i) {
        (void)pi_update(&pi, &CFG, 3.0f, 0.0f, 0.01f);
    }
    assert_true(pi.integ <= 5.0f);
    /* the error reverses: the output leaves the limit in the very next step */
    const float u = pi_update(&pi, &CFG, -1.0f, 0.0f, 0.01f);
    assert_true(u < 5.0f);
    /* integrating toward the inside is allowed while saturated */
    pi_reset(&pi, 0.0f, 0.0f);
    (void)pi_update(&pi, &CFG, 10.0f, 0.0f, 0.01f); /* saturated by P alone */
    const float i0 = pi.integ;
    (void)pi_update(&pi, &CFG, 10.0f, 0.0f, 0.01f);
    assert_float_equal(pi.integ, i0, 0.0f); /* held: would wind further */
}

static void test_integrator_bounded_by_span(void **state)
{
    (void)state;
    /* with a large feed-forward the output is inside the limits while I grows; I stays
     * within the output span */
    pi_t pi = {0};
    pi_reset(&pi, 0.0f, 0.0f);
    for (int i = 0; i < 100000; ++i) {
        (void)pi_update(&pi, &CFG, 1.0f, -1000.0f, 0.01f);
    }
    assert_true(pi.integ <= 10.0f + 1e-6f);
}

static void test_nan_inf_rejected_output_held(void **state)
{
    (void)state;
    pi_t pi = {0};
    pi_reset(&pi, 0.0f, 0.0f);
    const float u = pi_update(&pi, &CFG, 0.5f, 0.0f, 0.01f);
    const float integ = pi.integ;
    assert_float_equal(pi_update(&pi, &CFG, NAN, 0.0f, 0.01f), u, 0.0f);
    assert_float_equal(pi_update(&pi, &CFG, INFINITY, 0.0f, 0.01f), u, 0.0f);
    assert_float_equal(pi_update(&pi, &CFG, 0.5f, NAN, 0.01f), u, 0.0f);
    assert_float_equal(pi_update(&pi, &CFG, 0.5f, 0.0f, NAN), u, 0.0f);
    assert_float_equal(pi_update(&pi, &CFG, 0.5f, 0.0f, 0.0f), u, 0.0f);
    assert_float_equal(pi_update(&pi, &CFG, 0.5f, 0.0f, -0.01f), u, 0.0f);
    assert_float_equal(pi.integ, integ, 0.0f);
    assert_int_equal(pi.rejected, 6);
    assert_true(isfinite(pi_update(&pi, &CFG, 0.5f, 0.0f, 0.01f)));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_proportional_and_integral),
        cmocka_unit_test(test_clamps_output),
        cmocka_unit_test(test_anti_windup_recovers_at_once),
        cmocka_unit_test(test_integrator_bounded_by_span),
        cmocka_unit_test(test_nan_inf_rejected_output_held),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
