/* Unit tests of firmware/core/ramp: constant acceleration, no overshoot, hold, bad input. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>

#include "unity.h"

#include "ramp.h"

static void test_zero_to_twenty_in_25_s(void)
{
    ramp_t r = {0};
    ramp_reset(&r, 0.0f);
    TEST_ASSERT_EQUAL_INT64(0, ramp_set(&r, 20.0f, 0.8f));
    for (int k = 1; k <= 25000; ++k) {
        (void)ramp_step(&r, 0.001f);
        if (k == 12500) {
            TEST_ASSERT_FLOAT_WITHIN(2e-3f, 10.0f, r.out);
            TEST_ASSERT_FLOAT_WITHIN(1e-6f, 0.8f, r.acc);
        }
    }
    TEST_ASSERT_FLOAT_WITHIN(5e-3f, 20.0f, r.out);
    for (int k = 0; k < 100; ++k) {
        (void)ramp_step(&r, 0.001f);
        TEST_ASSERT_TRUE(r.out <= 20.0f);
    }
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 20.0f, r.out);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, r.acc);
}

static void test_down_and_lands_exactly(void)
{
    ramp_t r = {0};
    ramp_reset(&r, 5.0f);
    TEST_ASSERT_EQUAL_INT64(0, ramp_set(&r, 4.9995f, 1.0f));
    (void)ramp_step(&r, 0.001f);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 4.9995f, r.out); /* smaller than one step: lands on target */
    TEST_ASSERT_EQUAL_INT64(0, ramp_set(&r, 0.0f, 2.0f));
    (void)ramp_step(&r, 0.5f);
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, 3.9995f, r.out);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, -2.0f, r.acc);
}

static void test_hold_freezes(void)
{
    ramp_t r = {0};
    ramp_reset(&r, 0.0f);
    TEST_ASSERT_EQUAL_INT64(0, ramp_set(&r, 10.0f, 1.0f));
    (void)ramp_step(&r, 1.0f);
    r.hold = true;
    for (int i = 0; i < 10; ++i) {
        (void)ramp_step(&r, 0.1f);
    }
    TEST_ASSERT_FLOAT_WITHIN(1e-6f, 1.0f, r.out);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, r.acc);
    r.hold = false;
    (void)ramp_step(&r, 0.5f);
    TEST_ASSERT_FLOAT_WITHIN(1e-6f, 1.5f, r.out);
}

static void test_bad_inputs_ignored(void)
{
    ramp_t r = {0};
    ramp_reset(&r, 2.0f);
    TEST_ASSERT_EQUAL_INT64(0, ramp_set(&r, 3.0f, 1.0f));
    TEST_ASSERT_EQUAL_INT64(-RIG_EINVAL, ramp_set(&r, NAN, 1.0f));
    TEST_ASSERT_EQUAL_INT64(-RIG_EINVAL, ramp_set(&r, 5.0f, 0.0f));
    TEST_ASSERT_EQUAL_INT64(-RIG_EINVAL, ramp_set(&r, 5.0f, -1.0f));
    TEST_ASSERT_EQUAL_INT64(-RIG_EINVAL, ramp_set(&r, 5.0f, INFINITY));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 3.0f, r.target);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 2.0f, ramp_step(&r, NAN));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 2.0f, ramp_step(&r, -1.0f));
    TEST_ASSERT_FLOAT_WITHIN(1e-6f, 2.25f, ramp_step(&r, 0.25f));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_zero_to_twenty_in_25_s);
    RUN_TEST(test_down_and_lands_exactly);
    RUN_TEST(test_hold_freezes);
    RUN_TEST(test_bad_inputs_ignored);
    return UNITY_END();
}
