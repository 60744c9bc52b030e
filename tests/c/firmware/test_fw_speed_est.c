/* Unit tests of firmware/core/speed_est: constant speed, ramps, quantisation, the 32-bit
 * counter wrap, lost samples, resync. The encoder is simulated as floor(position). */
#include <math.h>
#include <stddef.h>
#include <stdint.h>

#include "unity.h"

#include "speed_est.h"

static const speed_est_cfg_t CFG = {
    .counts_per_rev = 2000.0f, .pole_rad_s = 60.0f, .resync_counts = 1000.0f};

/* count of a shaft at position pos (counts, double), offset so it wraps where we want */
static uint32_t enc(double pos, uint32_t offset)
{
    return offset + (uint32_t)(int64_t)floor(pos);
}

static double run_const(uint32_t offset, double hz, int steps, speed_est_t *s)
{
    speed_est_reset(s);
    double pos = 0.0;
    double err2 = 0.0;
    int n = 0;
    for (int k = 0; k < steps; ++k) {
        pos += hz * 2000.0 * 1e-3;
        speed_est_update(s, &CFG, enc(pos, offset), true, 0.001f);
        if (k > steps / 2) {
            const double e = (double)speed_est_hz(s, &CFG) - hz;
            err2 += e * e;
            ++n;
        }
    }
    return sqrt(err2 / n);
}

static void test_constant_speed_quantised(void)
{
    speed_est_t s = {0};
    /* 10 Hz = 20 counts/ms and an awkward 7.3217 Hz */
    TEST_ASSERT_TRUE(run_const(0u, 10.0, 2000, &s) < 0.002);
    TEST_ASSERT_TRUE(run_const(0u, 7.3217, 3000, &s) < 0.02);
    TEST_ASSERT_FLOAT_WITHIN(0.03f, 7.3217f, speed_est_hz(&s, &CFG));
    TEST_ASSERT_TRUE(run_const(0u, -3.0, 2000, &s) < 0.02); /* reverse */
    TEST_ASSERT_EQUAL_INT64(0, s.resyncs);
}

static void test_across_32_bit_wrap(void)
{
    speed_est_t s = {0};
    /* start 5000 counts before the wrap at 20 Hz: crosses 2^32 after 125 ms */
    const double rms = run_const(0xFFFFFFFFu - 5000u, 20.0, 2000, &s);
    TEST_ASSERT_TRUE(rms < 0.02);
    TEST_ASSERT_EQUAL_INT64(0, s.resyncs);
    TEST_ASSERT_TRUE(s.pos_int < 0x10000000u); /* the estimate wrapped too */
    /* and backwards across it */
    const double rms_rev = run_const(2000u, -15.0, 2000, &s);
    TEST_ASSERT_TRUE(rms_rev < 0.02);
    TEST_ASSERT_EQUAL_INT64(0, s.resyncs);
    TEST_ASSERT_TRUE(s.pos_int > 0xF0000000u);
}

static void test_ramp_without_lag(void)
{
    speed_est_t s = {0};
    speed_est_reset(&s);
    double pos = 0.0, hz = 0.0;
    double worst = 0.0;
    for (int k = 0; k < 20000; ++k) { /* 0 -> 16 Hz at 0.8 Hz/s */
        hz += 0.8 * 1e-3;
        pos += hz * 2000.0 * 1e-3;
        speed_est_update(&s, &CFG, enc(pos, 12345u), true, 0.001f);
        if (k > 1000) {
            const double e = fabs((double)speed_est_hz(&s, &CFG) - hz);
            worst = e > worst ? e : worst;
        }
    }
    TEST_ASSERT_TRUE(worst < 0.05);
    /* the mean error over the last second is ~0: third order, no lag at constant accel */
    double sum = 0.0;
    for (int k = 0; k < 1000; ++k) {
        hz += 0.8 * 1e-3;
        pos += hz * 2000.0 * 1e-3;
        speed_est_update(&s, &CFG, enc(pos, 12345u), true, 0.001f);
        sum += (double)speed_est_hz(&s, &CFG) - hz;
    }
    TEST_ASSERT_TRUE(fabs(sum / 1000.0) < 0.003);
}

static void test_missing_samples_predict(void)
{
    speed_est_t s = {0};
    (void)run_const(0u, 10.0, 1000, &s);
    /* 3 ms without a sample, then samples again: no resync, speed unchanged */
    const float before = speed_est_hz(&s, &CFG);
    for (int k = 0; k < 3; ++k) {
        speed_est_update(&s, &CFG, 0u, false, 0.001f);
    }
    TEST_ASSERT_FLOAT_WITHIN(1e-3f, before, speed_est_hz(&s, &CFG));
    TEST_ASSERT_EQUAL_INT64(0, s.resyncs);
}

static void test_jump_resyncs_and_bad_dt(void)
{
    speed_est_t s = {0};
    (void)run_const(0u, 5.0, 500, &s);
    const uint32_t c = s.pos_int;
    speed_est_update(&s, &CFG, c + 100000u, true, 0.001f);
    TEST_ASSERT_EQUAL_INT64(1, s.resyncs);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, speed_est_hz(&s, &CFG));
    TEST_ASSERT_EQUAL_INT64(c + 100000u, s.pos_int);
    speed_est_update(&s, &CFG, c, true, NAN);
    speed_est_update(&s, &CFG, c, true, 0.0f);
    TEST_ASSERT_EQUAL_INT64(2, s.rejected);
    TEST_ASSERT_EQUAL_INT64(c + 100000u, s.pos_int);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_constant_speed_quantised);
    RUN_TEST(test_across_32_bit_wrap);
    RUN_TEST(test_ramp_without_lag);
    RUN_TEST(test_missing_samples_predict);
    RUN_TEST(test_jump_resyncs_and_bad_dt);
    return UNITY_END();
}
