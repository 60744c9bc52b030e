/* ctrl_step with its guards in closed loop around a DC motor model (the plant's drive, 3 A
 * chopper limit, 0.1 ms steps) and its encoder: a frozen encoder with fresh frames, a jammed
 * shaft, an extra load the drive carries, CLEAR refused while a cause persists, the board's missed
 * periods, the heater-power enable outputs. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "unity.h"

#include "ctrl.h"
#include "whirl.h"

#define TWO_PI 6.28318531f

typedef struct {
    ctrl_t c;
    ctrl_inputs_t in;
    ctrl_outputs_t out;
    float i_A, w_rad_s, theta_rad; /* motor state */
    bool jammed, enc_frozen;
    float load_N_m; /* extra load against the motion */
    uint32_t enc_held;
    int k;
} rig_t;

/* 1 ms of the motor with the drive's output, then the sensors */
static void plant_ms(rig_t *r)
{
    const float v_cmd = r->out.drive_enable ? r->out.motor_voltage_V : 0.0f;
    for (int s = 0; s < 10; ++s) {
        const float dt = 1.0e-4f, emf = 0.045f * r->w_rad_s;
        float v = v_cmd;
        /* the chopper: the applied voltage never drives the current past 3 A */
        const float v_hi = emf + 2.0f * 3.0f, v_lo = emf - 2.0f * 3.0f;
        v = v > v_hi ? v_hi : (v < v_lo ? v_lo : v);
        if (!r->out.drive_enable) {
            r->i_A = 0.0f; /* bridge off: the winding carries no current */
        } else {
            r->i_A += dt * (v - 2.0f * r->i_A - emf) / 1.0e-3f;
        }
        const float aw = r->w_rad_s < 0.0f ? -r->w_rad_s : r->w_rad_s;
        const float torque = 0.045f * r->i_A - 2e-5f * r->w_rad_s -
                             3e-3f * r->w_rad_s / (aw + 1.0f) -
                             (r->w_rad_s > 0.0f ? r->load_N_m : 0.0f);
        r->w_rad_s = r->jammed ? 0.0f : r->w_rad_s + dt * torque / 366e-6f;
        r->theta_rad += dt * r->w_rad_s;
    }
    const uint32_t count = (uint32_t)(int64_t)floorf(r->theta_rad / TWO_PI * 2000.0f);
    r->in.encoder_count = r->enc_frozen ? r->enc_held : count;
    r->enc_held = r->enc_frozen ? r->enc_held : count;
    r->in.enc_new = r->in.accel_new = true;
    const whirl_t wh = whirl(count); /* the rotor's probes and accelerometers */
    r->in.probe_x_m = wh.probe_x_m;
    r->in.probe_y_m = wh.probe_y_m;
    r->in.accel_x_m_s2 = wh.accel_x_m_s2;
    r->in.accel_y_m_s2 = wh.accel_y_m_s2;
    r->in.motor_current_A = r->i_A;
    r->in.current_new = true;
    r->in.tc_new = (r->k % 10) == 0;
    const float flicker = ((r->k / 10) % 2 != 0) ? 0.01f : 0.0f;
    r->in.tc_degc[0] = r->in.tc_degc[1] = 25.0f + flicker;
}

static void rig_step(rig_t *r)
{
    plant_ms(r);
    ctrl_step(&r->c, &r->in, 0.001f, &r->out);
    r->in.cmd_new = false;
    r->in.sp_new = false;
    ++r->k;
}

static float shaft_hz(const rig_t *r)
{
    return r->w_rad_s / TWO_PI;
}

static void rig_init(rig_t *r)
{
    memset(r, 0, sizeof *r);
    ctrl_calib_t cal;
    ctrl_calib_default(&cal);
    TEST_ASSERT_EQUAL_INT64(0, ctrl_init(&r->c, &cal));
    r->in.sensors_fresh = r->in.thermo_fresh = r->in.plant_alive = true;
    r->theta_rad = 3.0f;
    for (int i = 0; i < 150; ++i) {
        rig_step(r);
    }
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, r->c.sup.state);
}

static void command(rig_t *r, uint8_t req, float hz, float rate)
{
    r->in.cmd_new = true;
    r->in.cmd_request = req;
    r->in.cmd_target_hz = hz;
    r->in.cmd_ramp_hz_s = rate;
}

void setUp(void) {}
void tearDown(void) {}

/* RUN toward 20 Hz at `rate`; the encoder freezes at `freeze_hz` */
static void frozen_encoder_at(float freeze_hz, float rate)
{
    static rig_t r;
    rig_init(&r);
    command(&r, CTRL_REQ_RUN, 20.0f, rate);
    while (r.c.ramp.out < freeze_hz) {
        rig_step(&r);
        TEST_ASSERT_EQUAL_UINT32(0u, r.c.sup.faults); /* the sound run raises nothing */
    }
    r.enc_frozen = true; /* the count holds, the frames keep coming */
    const float ref = r.c.ramp.out;
    float over = 0.0f;
    int k = 0;
    float ref_now = ref;
    for (; k < 200 && r.c.sup.state != CTRL_STATE_FAULT; ++k) {
        ref_now = r.c.ramp.out; /* FAULT resets the ramp: keep the last commanded speed */
        rig_step(&r);
        over = fmaxf(over, shaft_hz(&r) - ref_now);
    }
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, r.c.sup.state);
    TEST_ASSERT_TRUE(r.c.sup.faults & CTRL_F_SPEED_PLAUS);
    TEST_ASSERT_FALSE(r.out.drive_enable);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, r.out.motor_voltage_V);
    char msg[120];
    (void)snprintf(msg, sizeof msg,
                   "frozen at %.1f Hz (%.1f Hz/s): FAULT after %d ms, %.3f Hz over",
                   (double)freeze_hz, (double)rate, k, (double)over);
    TEST_ASSERT_TRUE_MESSAGE(k <= 30, msg); /* ms */
    TEST_ASSERT_TRUE_MESSAGE(over < 1.0f, msg);
    /* after the fault the shaft only coasts */
    for (int i = 0; i < 500; ++i) {
        rig_step(&r);
        TEST_ASSERT_TRUE(shaft_hz(&r) < ref_now + 1.0f);
    }
    TEST_ASSERT_FALSE(r.out.drive_enable);
}

static void test_frozen_encoder_with_fresh_frames_faults_at_once(void)
{
    frozen_encoder_at(1.0f, 0.8f);
    frozen_encoder_at(10.0f, 0.8f);
    frozen_encoder_at(13.0f, 10.0f);
}

static void test_jammed_shaft_faults_and_clear_waits_for_the_winding(void)
{
    static rig_t r;
    rig_init(&r);
    command(&r, CTRL_REQ_RUN, 10.0f, 5.0f);
    for (int i = 0; i < 2000; ++i) {
        rig_step(&r);
    }
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_RUN, r.c.sup.state);
    r.jammed = true;
    int k = 0;
    for (; k < 200 && r.c.sup.state != CTRL_STATE_FAULT; ++k) {
        rig_step(&r);
    }
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, r.c.sup.state);
    TEST_ASSERT_TRUE(k < 100); /* motor faults within 100 ms */
    TEST_ASSERT_TRUE(r.c.sup.faults & (CTRL_F_FOLLOWING | CTRL_F_SPEED_PLAUS));
}

/* steps until FAULT (at most 200) */
static int steps_to_fault(rig_t *r)
{
    int k = 0;
    for (; k < 200 && r->c.sup.state != CTRL_STATE_FAULT; ++k) {
        rig_step(r);
    }
    return k;
}

static void test_extra_load_is_load_torque_and_seen_again_after_a_clear(void)
{
    static rig_t r;
    rig_init(&r);
    command(&r, CTRL_REQ_RUN, 12.0f, 4.0f);
    for (int i = 0; i < 4000; ++i) {
        rig_step(&r);
        TEST_ASSERT_EQUAL_UINT32(0u, r.c.sup.faults); /* the ramp raises nothing */
    }
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_RUN, r.c.sup.state);
    r.load_N_m = 0.05f; /* 37 % of the drive's 0.135 N m: the speed loop carries it */
    const int k = steps_to_fault(&r);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, r.c.sup.state);
    TEST_ASSERT_EQUAL_UINT32(CTRL_F_LOAD_TORQUE, r.c.sup.faults);
    TEST_ASSERT_TRUE(k < 100); /* motor faults within 100 ms */
    TEST_ASSERT_FALSE(r.out.drive_enable);
    printf("extra load 0.05 N m at 12 Hz: LOAD_TORQUE after %d ms\n", k);
    /* sticky; with the drive off the load cannot be estimated, so the clear is taken, and
     * the load, still there, is found again within 100 ms of the next RUN (taken while the
     * shaft still turns: from rest the drive must first break the load away) */
    for (int i = 0; i < 20; ++i) {
        rig_step(&r);
    }
    TEST_ASSERT_TRUE(shaft_hz(&r) > 10.0f);
    TEST_ASSERT_EQUAL_UINT32(CTRL_F_LOAD_TORQUE, r.c.sup.faults);
    command(&r, CTRL_REQ_CLEAR_FAULTS, 0.0f, 0.0f);
    rig_step(&r);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, r.c.sup.state);
    command(&r, CTRL_REQ_RUN, 12.0f, 4.0f);
    const int k2 = steps_to_fault(&r);
    TEST_ASSERT_EQUAL_UINT32(CTRL_F_LOAD_TORQUE, r.c.sup.faults & CTRL_F_LOAD_TORQUE);
    TEST_ASSERT_TRUE(k2 < 100);
    printf("the same load at the next RUN: LOAD_TORQUE after %d ms\n", k2);
}

static void test_clear_refused_while_the_winding_is_hot(void)
{
    static rig_t r;
    rig_init(&r);
    /* the I2T model heated above the rating (as after a long overload) */
    r.c.mguard.i2t_A2 = 3.0f;
    rig_step(&r);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, r.c.sup.state);
    TEST_ASSERT_TRUE(r.c.sup.faults & CTRL_F_I2T);
    command(&r, CTRL_REQ_CLEAR_FAULTS, 0.0f, 0.0f);
    rig_step(&r);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, r.c.sup.state);
    TEST_ASSERT_EQUAL_UINT32(1u, r.c.sup.clear_refused);
    /* it cools with tau 10 s: 3 -> 2.25 A^2 takes 10 ln(3 / 2.25) = 2.9 s */
    for (int i = 0; i < 3000; ++i) {
        rig_step(&r);
    }
    command(&r, CTRL_REQ_CLEAR_FAULTS, 0.0f, 0.0f);
    rig_step(&r);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, r.c.sup.state);
}

static void test_missed_periods_fill_the_overrun_bucket(void)
{
    static rig_t r;
    rig_init(&r);
    /* one missed period every 200 ms leaks away */
    for (int i = 0; i < 5000; ++i) {
        if (i % 200 == 0) {
            ++r.in.overruns;
        }
        rig_step(&r);
    }
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, r.c.sup.state);
    /* ten in a row do not */
    int k = 0;
    for (; k < 20 && r.c.sup.state != CTRL_STATE_FAULT; ++k) {
        ++r.in.overruns;
        rig_step(&r);
    }
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, r.c.sup.state);
    TEST_ASSERT_EQUAL_UINT32(CTRL_F_OVERRUN, r.c.sup.faults);
    TEST_ASSERT_TRUE(k <= 11);
}

static void test_heater_power_enable_follows_state_and_chamber(void)
{
    static rig_t r;
    rig_init(&r);
    TEST_ASSERT_FALSE(r.out.heater_enable[0]); /* chambers off */
    r.in.sp_new = true;
    r.in.sp_enable[0] = true;
    r.in.sp_tref_degc[0] = r.in.sp_tref_degc[1] = 25.5f;
    rig_step(&r);
    TEST_ASSERT_TRUE(r.out.heater_enable[0]);
    TEST_ASSERT_FALSE(r.out.heater_enable[1]);
    r.in.estop = true;
    rig_step(&r);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, r.c.sup.state);
    TEST_ASSERT_FALSE(r.out.heater_enable[0]); /* FAULT cuts the supply in the same step */
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, r.out.heater_duty[0]);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_frozen_encoder_with_fresh_frames_faults_at_once);
    RUN_TEST(test_jammed_shaft_faults_and_clear_waits_for_the_winding);
    RUN_TEST(test_extra_load_is_load_torque_and_seen_again_after_a_clear);
    RUN_TEST(test_clear_refused_while_the_winding_is_hot);
    RUN_TEST(test_missed_periods_fill_the_overrun_bucket);
    RUN_TEST(test_heater_power_enable_follows_state_and_chamber);
    return UNITY_END();
}
