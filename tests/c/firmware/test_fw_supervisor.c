/* Unit tests of firmware/core/supervisor: every transition, sticky faults, masked warnings,
 * clear only when the cause is gone, counters. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "supervisor.h"

static uint8_t step(supervisor_t *s, uint16_t causes, bool ready, bool stopped, uint8_t req)
{
    const supervisor_in_t in = {
        .causes = causes, .ready = ready, .stopped = stopped, .request = req};
    return supervisor_step(s, &in, CTRL_F_ALL);
}

static void to_run(supervisor_t *s)
{
    supervisor_init(s);
    assert_int_equal(step(s, 0, true, false, CTRL_REQ_NONE), CTRL_STATE_IDLE);
    assert_int_equal(step(s, 0, true, false, CTRL_REQ_RUN), CTRL_STATE_RUN);
}

static void test_boot_waits_for_ready(void **state)
{
    (void)state;
    supervisor_t s;
    supervisor_init(&s);
    assert_int_equal(s.state, CTRL_STATE_BOOT);
    assert_int_equal(step(&s, 0, false, false, CTRL_REQ_RUN), CTRL_STATE_BOOT);
    assert_int_equal(s.req_ignored, 1);
    assert_int_equal(step(&s, 0, true, false, CTRL_REQ_NONE), CTRL_STATE_IDLE);
    assert_int_equal(s.transitions, 1);
}

static void test_run_hold_run_stop_idle(void **state)
{
    (void)state;
    supervisor_t s;
    to_run(&s);
    assert_int_equal(step(&s, 0, true, false, CTRL_REQ_HOLD), CTRL_STATE_HOLD);
    assert_int_equal(step(&s, 0, true, false, CTRL_REQ_HOLD), CTRL_STATE_HOLD);
    assert_int_equal(step(&s, 0, true, false, CTRL_REQ_RUN), CTRL_STATE_RUN);
    assert_int_equal(step(&s, 0, true, false, CTRL_REQ_RUN), CTRL_STATE_RUN); /* new target */
    assert_int_equal(step(&s, 0, true, false, CTRL_REQ_STOP), CTRL_STATE_STOP);
    assert_int_equal(step(&s, 0, true, false, CTRL_REQ_NONE), CTRL_STATE_STOP); /* spinning */
    assert_int_equal(step(&s, 0, true, false, CTRL_REQ_HOLD), CTRL_STATE_STOP); /* ignored */
    assert_int_equal(step(&s, 0, true, false, CTRL_REQ_RUN), CTRL_STATE_STOP);  /* ignored */
    assert_int_equal(s.req_ignored, 2);
    assert_int_equal(step(&s, 0, true, true, CTRL_REQ_NONE), CTRL_STATE_IDLE);
    assert_int_equal(s.transitions, 6);
}

static void test_hold_to_stop_and_idle_ignores(void **state)
{
    (void)state;
    supervisor_t s;
    to_run(&s);
    assert_int_equal(step(&s, 0, true, false, CTRL_REQ_HOLD), CTRL_STATE_HOLD);
    assert_int_equal(step(&s, 0, true, false, CTRL_REQ_STOP), CTRL_STATE_STOP);
    assert_int_equal(step(&s, 0, true, true, CTRL_REQ_NONE), CTRL_STATE_IDLE);
    assert_int_equal(step(&s, 0, true, true, CTRL_REQ_HOLD), CTRL_STATE_IDLE);
    assert_int_equal(step(&s, 0, true, true, CTRL_REQ_STOP), CTRL_STATE_IDLE);
    assert_int_equal(s.req_ignored, 2);
    assert_int_equal(step(&s, 0, true, true, CTRL_REQ_SET_SPEED), CTRL_STATE_IDLE);
    assert_int_equal(s.req_ignored, 2); /* SET_SPEED is valid in any state */
}

static void test_fault_from_every_state(void **state)
{
    (void)state;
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
        assert_int_equal(step(&s, CTRL_F_CONTACT, true, false, CTRL_REQ_NONE), CTRL_STATE_FAULT);
        assert_int_equal(s.faults, CTRL_F_CONTACT);
        assert_int_equal(s.fault_entries, 1);
        assert_int_equal(before, target);
    }
}

static void test_faults_sticky_and_clear_rules(void **state)
{
    (void)state;
    supervisor_t s;
    to_run(&s);
    assert_int_equal(step(&s, CTRL_F_OVERSPEED, true, false, CTRL_REQ_NONE), CTRL_STATE_FAULT);
    /* cause gone: the fault stays (sticky), requests are ignored */
    assert_int_equal(step(&s, 0, true, false, CTRL_REQ_RUN), CTRL_STATE_FAULT);
    assert_int_equal(s.faults, CTRL_F_OVERSPEED);
    assert_int_equal(s.req_ignored, 1);
    /* a second cause latches too */
    assert_int_equal(step(&s, CTRL_F_ESTOP, true, false, CTRL_REQ_NONE), CTRL_STATE_FAULT);
    assert_int_equal(s.faults, CTRL_F_OVERSPEED | CTRL_F_ESTOP);
    /* clear while the e-stop is still present: refused */
    assert_int_equal(step(&s, CTRL_F_ESTOP, true, false, CTRL_REQ_CLEAR), CTRL_STATE_FAULT);
    assert_int_equal(s.clear_refused, 1);
    assert_int_equal(s.faults, CTRL_F_OVERSPEED | CTRL_F_ESTOP);
    /* cause gone: clear leaves FAULT to IDLE and resets the bits, counters stay */
    assert_int_equal(step(&s, 0, true, false, CTRL_REQ_CLEAR), CTRL_STATE_IDLE);
    assert_int_equal(s.faults, 0);
    assert_int_equal(s.fault_entries, 1);
    assert_int_equal(s.cause_count[3], 1);
    assert_int_equal(s.cause_count[0], 1);
    /* FAULT never goes anywhere on its own */
    assert_int_equal(step(&s, CTRL_F_SENSOR_STALE, true, true, CTRL_REQ_NONE), CTRL_STATE_FAULT);
    for (int i = 0; i < 10; ++i) {
        assert_int_equal(step(&s, 0, true, true, CTRL_REQ_NONE), CTRL_STATE_FAULT);
    }
}

static void test_masked_causes_are_warnings(void **state)
{
    (void)state;
    supervisor_t s;
    supervisor_init(&s);
    const uint16_t mask = (uint16_t)(CTRL_F_ALL & ~CTRL_F_CONTACT);
    supervisor_in_t in = {.causes = 0, .ready = true};
    assert_int_equal(supervisor_step(&s, &in, mask), CTRL_STATE_IDLE);
    in.causes = CTRL_F_CONTACT;
    assert_int_equal(supervisor_step(&s, &in, mask), CTRL_STATE_IDLE);
    assert_int_equal(s.warnings, CTRL_F_CONTACT);
    assert_int_equal(s.faults, 0);
    in.causes = 0;
    in.request = CTRL_REQ_CLEAR;
    assert_int_equal(supervisor_step(&s, &in, mask), CTRL_STATE_IDLE);
    assert_int_equal(s.warnings, 0);
}

static void test_fault_in_same_step_as_request(void **state)
{
    (void)state;
    supervisor_t s;
    supervisor_init(&s);
    (void)step(&s, 0, true, false, CTRL_REQ_NONE);
    /* RUN and a fault in the same step: FAULT wins */
    assert_int_equal(step(&s, CTRL_F_TC_A, true, false, CTRL_REQ_RUN), CTRL_STATE_FAULT);
    /* CLEAR with a fault cause that appears in the same step: refused */
    assert_int_equal(step(&s, CTRL_F_TC_A, true, false, CTRL_REQ_CLEAR), CTRL_STATE_FAULT);
    assert_int_equal(s.clear_refused, 1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_boot_waits_for_ready),
        cmocka_unit_test(test_run_hold_run_stop_idle),
        cmocka_unit_test(test_hold_to_stop_and_idle_ignores),
        cmocka_unit_test(test_fault_from_every_state),
        cmocka_unit_test(test_faults_sticky_and_clear_rules),
        cmocka_unit_test(test_masked_causes_are_warnings),
        cmocka_unit_test(test_fault_in_same_step_as_request),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
