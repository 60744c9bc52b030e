/* Unit tests of posix_rt/rt_hist.c (lateness histogram) and posix_rt/stop_signal.c. */
#include <signal.h>
#include <stdint.h>
#include <string.h>

#include "unity.h"

#include "rt_hist.h"
#include "rt_setup.h"
#include "stop_signal.h"

static rt_hist_t g_h;

void setUp(void)
{
    memset(&g_h, 0, sizeof g_h);
}

static void test_empty_histogram_reports_zero(void)
{
    TEST_ASSERT_EQUAL_INT64(0, rt_hist_pct(&g_h, 0.5));
    TEST_ASSERT_EQUAL_INT64(0, rt_hist_pct(&g_h, 0.99));
    TEST_ASSERT_EQUAL_DOUBLE(0.0, rt_hist_mean(&g_h));
}

static void test_percentiles_are_the_smallest_bin_holding_the_share(void)
{
    for (int64_t us = 1; us <= 100; ++us) {
        rt_hist_add(&g_h, us);
    }
    TEST_ASSERT_EQUAL_UINT64(100u, g_h.n);
    TEST_ASSERT_EQUAL_INT64(50, rt_hist_pct(&g_h, 0.5));
    TEST_ASSERT_EQUAL_INT64(99, rt_hist_pct(&g_h, 0.99));
    TEST_ASSERT_EQUAL_INT64(100, rt_hist_pct(&g_h, 1.0));
    TEST_ASSERT_EQUAL_INT64(100, g_h.max_us);
    TEST_ASSERT_EQUAL_DOUBLE(50.5, rt_hist_mean(&g_h));
}

static void test_negative_samples_count_as_zero(void)
{
    rt_hist_add(&g_h, -7);
    TEST_ASSERT_EQUAL_UINT32(1u, g_h.bins[0]);
    TEST_ASSERT_EQUAL_INT64(0, g_h.max_us);
}

static void test_overflow_bin_keeps_the_exact_maximum(void)
{
    rt_hist_add(&g_h, 3);
    rt_hist_add(&g_h, 250000); /* 250 ms: beyond the last 1 us bin */
    TEST_ASSERT_EQUAL_UINT32(1u, g_h.bins[RT_HIST_MAX_US]);
    TEST_ASSERT_EQUAL_INT64(250000, g_h.max_us);
    TEST_ASSERT_EQUAL_INT64(250000, rt_hist_pct(&g_h, 0.99)); /* not the bin's lower edge */
    TEST_ASSERT_EQUAL_INT64(3, rt_hist_pct(&g_h, 0.5));
}

static void test_stop_signal_records_the_signal(void)
{
    stop_signal_install();
    TEST_ASSERT_FALSE(stop_signal_requested());
    TEST_ASSERT_EQUAL_INT(0, stop_signal_number());
    TEST_ASSERT_EQUAL_INT(0, raise(SIGTERM));
    TEST_ASSERT_TRUE(stop_signal_requested());
    TEST_ASSERT_EQUAL_INT(SIGTERM, stop_signal_number());
}

static void test_sleep_until_a_past_deadline_returns_at_once(void)
{
    const int64_t t0 = rt_mono_ns();
    TEST_ASSERT_EQUAL_INT(0, rt_sleep_until(t0 - 1000000));
    TEST_ASSERT_TRUE(rt_mono_ns() - t0 < 100000000LL);
    const struct timespec ts = rt_timespec_of(1500000000LL);
    TEST_ASSERT_EQUAL_INT64(1, (int64_t)ts.tv_sec);
    TEST_ASSERT_EQUAL_INT64(500000000, (int64_t)ts.tv_nsec);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_empty_histogram_reports_zero);
    RUN_TEST(test_percentiles_are_the_smallest_bin_holding_the_share);
    RUN_TEST(test_negative_samples_count_as_zero);
    RUN_TEST(test_overflow_bin_keeps_the_exact_maximum);
    RUN_TEST(test_sleep_until_a_past_deadline_returns_at_once);
    RUN_TEST(test_stop_signal_records_the_signal);
    return UNITY_END();
}
