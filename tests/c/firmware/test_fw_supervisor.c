/* Unit tests of firmware/core/supervisor: every transition, sticky faults, masked warnings,
 * clear only when the cause is gone, counters. */
#include <stddef.h>
#include <stdint.h>

#include "unity.h"

#include "supervisor.h"

static uint8_t step(supervisor_t *s, uint32_t causes, bool ready, bool stopped, uint8_t req)
{
    const supervisor_in_t in = {
        .causes = causes, .ready = ready, .stopped = stopped, .request = req};
    return supervisor_step(s, &in, CTRL_F_ALL);
}

static void to_run(supervisor_t *s)
{
    supervisor_init(s);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, step(s, 0, true, false, CTRL_REQ_NONE));
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_RUN, step(s, 0, true, false, CTRL_REQ_RUN));
}

static void test_boot_waits_for_ready(void)
{
    supervisor_t s;
    supervisor_init(&s);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_BOOT, s.state);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_BOOT, step(&s, 0, false, false, CTRL_REQ_RUN));
    TEST_ASSERT_EQUAL_INT64(1, s.req_ignored);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, step(&s, 0, true, false, CTRL_REQ_NONE));
    TEST_ASSERT_EQUAL_INT64(1, s.transitions);
}

static void test_run_hold_run_stop_idle(void)
{
    supervisor_t s;
    to_run(&s);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_HOLD, step(&s, 0, true, false, CTRL_REQ_HOLD));
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_HOLD, step(&s, 0, true, false, CTRL_REQ_HOLD));
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_RUN, step(&s, 0, true, false, CTRL_REQ_RUN));
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_RUN,
                            step(&s, 0, true, false, CTRL_REQ_RUN)); /* new target */
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_STOP, step(&s, 0, true, false, CTRL_REQ_STOP));
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_STOP,
                            step(&s, 0, true, false, CTRL_REQ_NONE)); /* spinning */
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_STOP, step(&s, 0, true, false, CTRL_REQ_HOLD)); /* ignored */
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_STOP, step(&s, 0, true, false, CTRL_REQ_RUN));  /* ignored */
    TEST_ASSERT_EQUAL_INT64(2, s.req_ignored);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, step(&s, 0, true, true, CTRL_REQ_NONE));
    TEST_ASSERT_EQUAL_INT64(6, s.transitions);
}

static void test_hold_to_stop_and_idle_ignores(void)
{
    supervisor_t s;
    to_run(&s);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_HOLD, step(&s, 0, true, false, CTRL_REQ_HOLD));
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_STOP, step(&s, 0, true, false, CTRL_REQ_STOP));
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, step(&s, 0, true, true, CTRL_REQ_NONE));
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, step(&s, 0, true, true, CTRL_REQ_HOLD));
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, step(&s, 0, true, true, CTRL_REQ_STOP));
    TEST_ASSERT_EQUAL_INT64(2, s.req_ignored);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, step(&s, 0, true, true, CTRL_REQ_SET_SPEED));
    TEST_ASSERT_EQUAL_INT64(2, s.req_ignored); /* SET_SPEED is valid in any state */
}

static void test_fault_from_every_state(void)
{
    const uint8_t reqs[] = {CTRL_REQ_NONE, CTRL_REQ_RUN, CTRL_REQ_HOLD, CTRL_REQ_STOP};
    for (unsigned target = 0; target < 5; ++target) {
        supervisor_t s;
        supervisor_init(&s);
        if (target >= 1) {
            (void)step(&s, 0, true, false, CTRL_REQ_NONE);
        }
        for (unsigned i = 1; i < target && i < 4; ++i) {
            (void)step(&s, 0, true, false, reqs[i]);
        }
        const uint8_t before = s.state;
        TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT,
                                step(&s, CTRL_F_CONTACT, true, false, CTRL_REQ_NONE));
        TEST_ASSERT_EQUAL_INT64(CTRL_F_CONTACT, s.faults);
        TEST_ASSERT_EQUAL_INT64(1, s.fault_entries);
        TEST_ASSERT_EQUAL_INT64(target, before);
    }
}

static void test_faults_sticky_and_clear_rules(void)
{
    supervisor_t s;
    to_run(&s);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT,
                            step(&s, CTRL_F_OVERSPEED, true, false, CTRL_REQ_NONE));
    /* cause gone: the fault stays (sticky), requests are ignored */
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, step(&s, 0, true, false, CTRL_REQ_RUN));
    TEST_ASSERT_EQUAL_INT64(CTRL_F_OVERSPEED, s.faults);
    TEST_ASSERT_EQUAL_INT64(1, s.req_ignored);
    /* a second cause latches too */
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, step(&s, CTRL_F_ESTOP, true, false, CTRL_REQ_NONE));
    TEST_ASSERT_EQUAL_INT64(CTRL_F_OVERSPEED | CTRL_F_ESTOP, s.faults);
    /* clear while the e-stop is still present: refused */
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT,
                            step(&s, CTRL_F_ESTOP, true, false, CTRL_REQ_CLEAR_FAULTS));
    TEST_ASSERT_EQUAL_INT64(1, s.clear_refused);
    TEST_ASSERT_EQUAL_INT64(CTRL_F_OVERSPEED | CTRL_F_ESTOP, s.faults);
    /* cause gone: clear leaves FAULT to IDLE and resets the bits, counters stay */
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, step(&s, 0, true, false, CTRL_REQ_CLEAR_FAULTS));
    TEST_ASSERT_EQUAL_INT64(0, s.faults);
    TEST_ASSERT_EQUAL_INT64(1, s.fault_entries);
    TEST_ASSERT_EQUAL_INT64(1, s.cause_count[3]);
    TEST_ASSERT_EQUAL_INT64(1, s.cause_count[0]);
    /* FAULT never goes anywhere on its own */
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT,
                            step(&s, CTRL_F_SENSOR_STALE, true, true, CTRL_REQ_NONE));
    for (int i = 0; i < 10; ++i) {
        TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, step(&s, 0, true, true, CTRL_REQ_NONE));
    }
}

static void test_masked_causes_are_warnings(void)
{
    supervisor_t s;
    supervisor_init(&s);
    const uint32_t mask = CTRL_F_ALL & ~CTRL_F_CONTACT;
    supervisor_in_t in = {.causes = 0, .ready = true};
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, supervisor_step(&s, &in, mask));
    in.causes = CTRL_F_CONTACT;
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, supervisor_step(&s, &in, mask));
    TEST_ASSERT_EQUAL_INT64(CTRL_F_CONTACT, s.warnings);
    TEST_ASSERT_EQUAL_INT64(0, s.faults);
    in.causes = 0;
    in.request = CTRL_REQ_CLEAR_FAULTS;
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, supervisor_step(&s, &in, mask));
    TEST_ASSERT_EQUAL_INT64(0, s.warnings);
}

static void test_fault_in_same_step_as_request(void)
{
    supervisor_t s;
    supervisor_init(&s);
    (void)step(&s, 0, true, false, CTRL_REQ_NONE);
    /* RUN and a fault in the same step: FAULT wins */
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, step(&s, CTRL_F_TC_A, true, false, CTRL_REQ_RUN));
    /* CLEAR with a fault cause that appears in the same step: refused */
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT,
                            step(&s, CTRL_F_TC_A, true, false, CTRL_REQ_CLEAR_FAULTS));
    TEST_ASSERT_EQUAL_INT64(1, s.clear_refused);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_boot_waits_for_ready);
    RUN_TEST(test_run_hold_run_stop_idle);
    RUN_TEST(test_hold_to_stop_and_idle_ignores);
    RUN_TEST(test_fault_from_every_state);
    RUN_TEST(test_faults_sticky_and_clear_rules);
    RUN_TEST(test_masked_causes_are_warnings);
    RUN_TEST(test_fault_in_same_step_as_request);
    return UNITY_END();
}
