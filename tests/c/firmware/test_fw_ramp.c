/* Unit tests of firmware/core/ramp: constant acceleration, no overshoot, hold, bad input. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "ramp.h"

static void test_zero_to_twenty_in_25_s(void **state)
{
    (void)state;
    ramp_t r = {0};
    ramp_reset(&r, 0.0f);
    assert_int_equal(ramp_set(&r, 20.0f, 0.8f), 0);
    for (int k = 1; k <= 25000; ++k) {
        (void)ramp_step(&r, 0.001f);
        if (k == 12500) {
            assert_float_equal(r.out, 10.0f, 2e-3f);
            assert_float_equal(r.acc, 0.8f, 1e-6f);
        }
    }
    assert_float_equal(r.out, 20.0f, 5e-3f);
    for (int k = 0; k < 100; ++k) {
        (void)ramp_step(&r, 0.001f);
        assert_true(r.out <= 20.0f);
    }
    assert_float_equal(r.out, 20.0f, 0.0f);
    assert_float_equal(r.acc, 0.0f, 0.0f);
}

static void test_down_and_lands_exactly(void **state)
{
    (void)state;
    ramp_t r = {0};
    ramp_reset(&r, 5.0f);
    assert_int_equal(ramp_set(&r, 4.9995f, 1.0f), 0);
    (void)ramp_step(&r, 0.001f);
    assert_float_equal(r.out, 4.9995f, 0.0f); /* smaller than one step: lands on target */
    assert_int_equal(ramp_set(&r, 0.0f, 2.0f), 0);
    (void)ramp_step(&r, 0.5f);
    assert_float_equal(r.out, 3.9995f, 1e-5f);
    assert_float_equal(r.acc, -2.0f, 0.0f);
}

static void test_hold_freezes(void **state)
{
    (void)state;
    ramp_t r = {0};
    ramp_reset(&r, 0.0f);
    assert_int_equal(ramp_set(&r, 10.0f, 1.0f), 0);
    (void)ramp_step(&r, 1.0f);
    r.hold = true;
    for (int i = 0; i < 10; ++i) {
        (void)ramp_step(&r, 0.1f);
    }
    assert_float_equal(r.out, 1.0f, 1e-6f);
    assert_float_equal(r.acc, 0.0f, 0.0f);
    r.hold = false;
    (void)ramp_step(&r, 0.5f);
    assert_float_equal(r.out, 1.5f, 1e-6f);
}

static void test_bad_inputs_ignored(void **state)
{
    (void)state;
    ramp_t r = {0};
    ramp_reset(&r, 2.0f);
    assert_int_equal(ramp_set(&r, 3.0f, 1.0f), 0);
    assert_int_equal(ramp_set(&r, NAN, 1.0f), -1);
    assert_int_equal(ramp_set(&r, 5.0f, 0.0f), -1);
    assert_int_equal(ramp_set(&r, 5.0f, -1.0f), -1);
    assert_int_equal(ramp_set(&r, 5.0f, INFINITY), -1);
    assert_float_equal(r.target, 3.0f, 0.0f);
    assert_float_equal(ramp_step(&r, NAN), 2.0f, 0.0f);
    assert_float_equal(ramp_step(&r, -1.0f), 2.0f, 0.0f);
    assert_float_equal(ramp_step(&r, 0.25f), 2.25f, 1e-6f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_zero_to_twenty_in_25_s),
        cmocka_unit_test(test_down_and_lands_exactly),
        cmocka_unit_test(test_hold_freezes),
        cmocka_unit_test(test_bad_inputs_ignored),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
