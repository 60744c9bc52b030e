/* Unit tests of firmware/core/ctrl: ctrl_step as a pure function of (state, inputs, dt):
 * boot, run, every fault cause, FAULT zeroing outputs in the same step, NaN/Inf held out,
 * command validation. No plant: inputs are synthetic. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "unity.h"

#include "ctrl.h"
#include "whirl.h"

typedef struct {
    ctrl_t c;
    ctrl_inputs_t in;
    ctrl_outputs_t out;
    double pos;      /* [counts] simulated shaft */
    double hz;       /* [Hz] simulated shaft speed */
    bool hz_fixed;   /* hz set by the test; otherwise the shaft follows the speed reference */
    float tc[2];     /* [degC] thermocouple base value; rig_step adds 0.01 degC flicker */
    bool tc_still;   /* no flicker (frozen sensor) */
    bool own_probes; /* the test sets the probes; otherwise a sound rotor's (whirl.h) */
    int k;
} rig_t;

static void rig_step(rig_t *r)
{
    if (!r->hz_fixed) {
        r->hz = (double)r->c.ramp.out;
    }
    r->pos += r->hz * 2000.0 * 1e-3;
    r->in.encoder_count = (uint32_t)(int64_t)floor(r->pos);
    r->in.enc_new = r->in.accel_new = true;
    const whirl_t wh = whirl(r->in.encoder_count);
    if (!r->own_probes) {
        r->in.probe_x_m = wh.probe_x_m;
        r->in.probe_y_m = wh.probe_y_m;
    }
    r->in.accel_x_m_s2 = wh.accel_x_m_s2;
    r->in.accel_y_m_s2 = wh.accel_y_m_s2;
    r->in.tc_new = (r->k % 10) == 0;
    const float flicker = (!r->tc_still && (r->k / 10) % 2 != 0) ? 0.01f : 0.0f;
    r->in.tc_degc[0] = r->tc[0] + flicker;
    r->in.tc_degc[1] = r->tc[1] + flicker;
    ctrl_step(&r->c, &r->in, 0.001f, &r->out);
    r->in.cmd_new = false;
    r->in.sp_new = false;
    ++r->k;
}

static void rig_steps(rig_t *r, int n)
{
    for (int i = 0; i < n; ++i) {
        rig_step(r);
    }
}

static void rig_init(rig_t *r)
{
    memset(r, 0, sizeof *r);
    TEST_ASSERT_EQUAL_INT64(-RIG_EINVAL, ctrl_init(&r->c, NULL)); /* NULL: defaults, reported */
    ctrl_calib_t cal;
    ctrl_calib_default(&cal);
    /* no chamber physics here: the thermocouples do not answer the heaters, which the heater
     * guard rightly calls failed heaters (it is tested in test_fw_heater_guard.c) */
    cal.heater_fail_K = cal.heater_stuck_K = cal.chamber_xcheck_K = 1.0e6f;
    TEST_ASSERT_EQUAL_INT64(0, ctrl_init(&r->c, &cal));
    r->in.sensors_fresh = r->in.thermo_fresh = r->in.plant_alive = true;
    r->tc[0] = r->tc[1] = 25.0f;
    r->pos = 1.0e6;
}

static void command(rig_t *r, uint8_t req, float hz, float rate)
{
    r->in.cmd_new = true;
    r->in.cmd_request = req;
    r->in.cmd_target_hz = hz;
    r->in.cmd_ramp_hz_s = rate;
}

static void to_idle(rig_t *r)
{
    rig_init(r);
    rig_steps(r, 150);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, r->c.sup.state);
}

static void test_boot_idle_run(void)
{
    rig_t r;
    rig_init(&r);
    rig_steps(&r, 50);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_BOOT, r.c.sup.state); /* boot_min_s = 0.1 s */
    TEST_ASSERT_FALSE(r.out.drive_enable);
    rig_steps(&r, 100);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, r.c.sup.state);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, r.out.motor_voltage_V);
    command(&r, CTRL_REQ_RUN, 10.0f, 2.0f);
    rig_step(&r);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_RUN, r.c.sup.state);
    TEST_ASSERT_TRUE(r.out.drive_enable);
    TEST_ASSERT_TRUE(r.out.motor_voltage_V > 0.0f); /* feed-forward of the acceleration */
    rig_steps(&r, 999);
    TEST_ASSERT_FLOAT_WITHIN(0.01f, 2.0f, r.c.ramp.out);
    /* HOLD freezes the reference */
    command(&r, CTRL_REQ_HOLD, 0.0f, 0.0f);
    rig_steps(&r, 500);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_HOLD, r.c.sup.state);
    TEST_ASSERT_FLOAT_WITHIN(0.01f, 2.0f, r.c.ramp.out);
    /* STOP ramps down; with the shaft at rest STOP ends in IDLE */
    command(&r, CTRL_REQ_STOP, 0.0f, 0.0f);
    rig_steps(&r, 1100);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, r.c.sup.state);
    TEST_ASSERT_FALSE(r.out.drive_enable);
}

static void test_fault_zeroes_outputs_same_step(void)
{
    rig_t r;
    to_idle(&r);
    r.in.sp_new = true;
    r.in.sp_enable[0] = r.in.sp_enable[1] = true;
    r.in.sp_tref_degc[0] = r.in.sp_tref_degc[1] = 60.0f;
    command(&r, CTRL_REQ_RUN, 5.0f, 5.0f);
    rig_steps(&r, 500);
    TEST_ASSERT_TRUE(r.out.heater_duty[0] > 0.0f);
    TEST_ASSERT_TRUE(r.out.motor_voltage_V > 0.0f);
    r.in.plant_contact = true;
    rig_step(&r);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, r.c.sup.state);
    TEST_ASSERT_EQUAL_INT64(CTRL_F_CONTACT, r.c.sup.faults);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, r.out.motor_voltage_V);
    TEST_ASSERT_FALSE(r.out.drive_enable);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, r.out.heater_duty[0]);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, r.out.heater_duty[1]);
    /* outputs stay zero in FAULT even with the cause gone and a RUN request */
    r.in.plant_contact = false;
    command(&r, CTRL_REQ_RUN, 5.0f, 5.0f);
    rig_steps(&r, 100);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, r.out.motor_voltage_V);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, r.out.heater_duty[0]);
    command(&r, CTRL_REQ_CLEAR_FAULTS, 0.0f, 0.0f);
    rig_step(&r);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, r.c.sup.state);
}

static void expect_fault(rig_t *r, uint16_t bit, int max_steps)
{
    for (int i = 0; i < max_steps && r->c.sup.state != CTRL_STATE_FAULT; ++i) {
        rig_step(r);
    }
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, r->c.sup.state);
    TEST_ASSERT_TRUE((r->c.sup.faults & bit) != 0u);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, r->out.motor_voltage_V);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, r->out.heater_duty[0]);
}

static void test_each_fault_cause(void)
{
    rig_t r;
    to_idle(&r);
    r.in.estop = true;
    expect_fault(&r, CTRL_F_ESTOP, 1);

    to_idle(&r);
    r.in.plant_alive = false;
    expect_fault(&r, CTRL_F_PLANT_HB_LOST, 1);

    to_idle(&r);
    r.in.sensors_fresh = false;
    expect_fault(&r, CTRL_F_SENSOR_STALE, 1);

    to_idle(&r);
    r.in.thermo_fresh = false;
    expect_fault(&r, CTRL_F_SENSOR_STALE, 1);

    to_idle(&r);
    r.hz = 26.0; /* shaft driven above 25 Hz */
    r.hz_fixed = true;
    expect_fault(&r, CTRL_F_OVERSPEED, 500);

    to_idle(&r);
    r.tc[1] = 91.0f;
    expect_fault(&r, CTRL_F_OVERTEMP_B, 20);

    to_idle(&r);
    r.in.tc_flag[0] = true;
    expect_fault(&r, CTRL_F_TC_A, 20);

    to_idle(&r);
    r.tc[0] = 200.0f; /* implausible */
    expect_fault(&r, CTRL_F_TC_A, 20);

    to_idle(&r);
    r.tc_still = true; /* a thermocouple stuck on one value for tc_frozen_s = 5 s */
    expect_fault(&r, CTRL_F_TC_A | CTRL_F_TC_B, 5100);
    TEST_ASSERT_TRUE(r.k > 5000);

    to_idle(&r);
    r.in.rx_errors = 25u;
    expect_fault(&r, CTRL_F_CAN_ERRORS, 1);

    to_idle(&r);
    r.in.bus_off = true;
    expect_fault(&r, CTRL_F_CAN_ERRORS, 1);
}

static void test_can_errors_leak_below_threshold(void)
{
    rig_t r;
    to_idle(&r);
    /* 5 errors every 1 s: the bucket leaks 10/s, never reaches 20 */
    for (int s = 0; s < 10; ++s) {
        r.in.rx_errors += 5u;
        rig_steps(&r, 1000);
    }
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, r.c.sup.state);
    /* a burst of 19 per 0.1 s does */
    for (int s = 0; s < 5 && r.c.sup.state != CTRL_STATE_FAULT; ++s) {
        r.in.rx_errors += 19u;
        rig_steps(&r, 100);
    }
    TEST_ASSERT_EQUAL_INT64(CTRL_F_CAN_ERRORS, r.c.sup.faults);
}

static void test_vibration_limit(void)
{
    rig_t r;
    to_idle(&r);
    r.hz = 10.0;
    r.hz_fixed = true;
    r.own_probes = true;
    /* 1.86 deg tilt amplitude once per revolution (over the 1.8 deg limit, within the probe
     * range): probe 0.03 m * 0.0325 rad = 0.975 mm */
    for (int i = 0; i < 1000 && r.c.sup.state != CTRL_STATE_FAULT; ++i) {
        /* a triangle wave once per revolution (no libm trig: glibc's static cos() hits an
         * instruction qemu-ppc 7.2 does not emulate; the monitor only sees max and min) */
        const double ph = fmod(r.pos, 2000.0) / 2000.0;
        const double tri = 4.0 * fabs(ph - 0.5) - 1.0;
        const double grow = i < 100 ? 0.01 * i : 1.0; /* a rotor's whirl grows, never jumps */
        r.in.probe_x_m = (float)(0.03 * 0.0325 * grow * tri);
        r.in.probe_y_m = (float)(0.03 * 0.01 * grow * -tri);
        rig_step(&r);
    }
    TEST_ASSERT_EQUAL_INT64(CTRL_F_VIBRATION, r.c.sup.faults);
    TEST_ASSERT_FLOAT_WITHIN(0.0005f, 0.0325f, r.c.vib.amp_alpha_rad);
    TEST_ASSERT_FLOAT_WITHIN(0.001f, 0.01f, r.c.vib.amp_beta_rad);
    TEST_ASSERT_TRUE(r.c.vib.revs >= 1u);
}

static void test_nan_inputs_held_out(void)
{
    rig_t r;
    to_idle(&r);
    r.in.sp_new = true;
    r.in.sp_enable[0] = r.in.sp_enable[1] = true;
    r.in.sp_tref_degc[0] = r.in.sp_tref_degc[1] = 50.0f;
    rig_steps(&r, 200);
    const float duty = r.out.heater_duty[0];
    TEST_ASSERT_TRUE(duty > 0.0f);
    /* a few NaN thermocouple samples: duty held, counted, no fault */
    r.tc[0] = NAN;
    rig_steps(&r, 50); /* 5 samples */
    TEST_ASSERT_FLOAT_WITHIN(0.0f, duty, r.out.heater_duty[0]);
    TEST_ASSERT_EQUAL_INT64(5, r.c.ch[0].nonfinite);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, r.c.sup.state);
    r.tc[0] = 25.0f;
    rig_steps(&r, 10);
    /* persistent NaN: thermocouple fault */
    r.tc[0] = INFINITY;
    expect_fault(&r, CTRL_F_TC_A, 200);

    /* NaN probes: skipped and counted, INPUT_INVALID after 20 in a row */
    to_idle(&r);
    r.own_probes = true;
    r.in.probe_x_m = NAN;
    rig_steps(&r, 19);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, r.c.sup.state);
    TEST_ASSERT_EQUAL_INT64(19, r.c.vib.nonfinite);
    expect_fault(&r, CTRL_F_INPUT_INVALID, 2);

    /* a non-finite dt rejects the whole step: outputs held */
    to_idle(&r);
    command(&r, CTRL_REQ_RUN, 5.0f, 5.0f);
    rig_steps(&r, 300);
    const ctrl_outputs_t before = r.out;
    ctrl_outputs_t o;
    ctrl_step(&r.c, &r.in, NAN, &o);
    ctrl_step(&r.c, &r.in, -0.001f, &o);
    ctrl_step(&r.c, &r.in, INFINITY, &o);
    TEST_ASSERT_EQUAL_INT64(3, r.c.bad_dt);
    TEST_ASSERT_EQUAL_MEMORY(&before, &o, sizeof o);
}

static void test_commands_validated(void)
{
    rig_t r;
    to_idle(&r);
    command(&r, CTRL_REQ_RUN, 30.0f, 1.0f); /* above max_target_hz */
    rig_step(&r);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, r.c.sup.state);
    command(&r, CTRL_REQ_RUN, 10.0f, NAN);
    rig_step(&r);
    command(&r, CTRL_REQ_RUN, 10.0f, 0.0f);
    rig_step(&r);
    command(&r, 9, 10.0f, 1.0f); /* unknown request */
    rig_step(&r);
    TEST_ASSERT_EQUAL_INT64(4, r.c.cmd_rejected);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, r.c.sup.state);
    r.in.sp_new = true;
    r.in.sp_enable[0] = true;
    r.in.sp_tref_degc[0] = 95.0f; /* above tref_max */
    r.in.sp_tref_degc[1] = 40.0f;
    rig_step(&r);
    TEST_ASSERT_EQUAL_INT64(5, r.c.cmd_rejected);
    TEST_ASSERT_FALSE(r.c.ch[0].enabled);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 40.0f, r.c.ch[1].target_degc);
    /* SET_SPEED in IDLE stores the target for the next RUN */
    command(&r, CTRL_REQ_SET_SPEED, 12.0f, 3.0f);
    rig_step(&r);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 12.0f, r.c.target_hz);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, r.c.sup.state);
}

static void test_calibration_checked(void)
{
    ctrl_calib_t cal;
    ctrl_calib_default(&cal);
    TEST_ASSERT_EQUAL_INT64(0, ctrl_calib_check(&cal));
    cal.est.pole_rad_s = NAN;
    TEST_ASSERT_EQUAL_INT64(-RIG_EINVAL, ctrl_calib_check(&cal));
    ctrl_calib_default(&cal);
    cal.max_target_hz = 26.0f; /* above over-speed */
    TEST_ASSERT_EQUAL_INT64(-RIG_EINVAL, ctrl_calib_check(&cal));
    ctrl_t c;
    TEST_ASSERT_EQUAL_INT64(-RIG_EINVAL, ctrl_init(&c, &cal));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 24.0f, c.cal.max_target_hz);
}

/* ctrl_calib_check checks the calibration by a table of field rules: every calibration it
 * accepts must also pass each module's own check of the configuration derived from it. Each
 * 4-byte field in turn is set to 0, -1, NaN, +Inf, 1e-30 and 1e30 (integer fields get the bit
 * patterns, which is harmless here). */
static void test_calibration_check_covers_the_modules(void)
{
    static const float BAD[] = {0.0f, -1.0f, NAN, INFINITY, 1e-30f, 1e30f};
    unsigned refused = 0u;
    for (size_t off = 0; off + sizeof(float) <= sizeof(ctrl_calib_t); off += sizeof(float)) {
        for (size_t b = 0; b < sizeof BAD / sizeof BAD[0]; ++b) {
            ctrl_calib_t cal;
            ctrl_calib_default(&cal);
            memcpy((unsigned char *)&cal + off, &BAD[b], sizeof(float));
            if (ctrl_calib_check(&cal) != 0) {
                ++refused;
                continue;
            }
            const motor_guard_cfg_t mg = ctrl_motor_guard_cfg(&cal);
            const heater_guard_cfg_t hg = ctrl_heater_guard_cfg(&cal);
            const sensor_guard_cfg_t sg = ctrl_sensor_guard_cfg(&cal);
            const tsched_cfg_t sc = ctrl_sched_cfg(&cal);
            TEST_ASSERT_EQUAL_INT_MESSAGE(0, motor_guard_cfg_check(&mg), "motor_guard");
            TEST_ASSERT_EQUAL_INT_MESSAGE(0, heater_guard_cfg_check(&hg), "heater_guard");
            TEST_ASSERT_EQUAL_INT_MESSAGE(0, sensor_guard_cfg_check(&sg), "sensor_guard");
            TEST_ASSERT_EQUAL_INT_MESSAGE(0, chamber_cfg_check_fast(&cal.chamber), "chamber");
            TEST_ASSERT_EQUAL_INT_MESSAGE(0, tsched_cfg_check(&sc), "tsched");
        }
    }
    TEST_ASSERT_TRUE(refused > 200u); /* the table refuses most of them */
}

/* The guards' and the schedule's configurations are derived once, when the calibration is
 * set, and follow a replaced calibration; a refused one changes nothing. */
static void test_set_calib_derives_the_guard_configurations(void)
{
    ctrl_calib_t cal;
    ctrl_calib_default(&cal);
    static ctrl_t c;
    TEST_ASSERT_EQUAL_INT64(0, ctrl_init(&c, &cal));
    const motor_guard_cfg_t mg0 = ctrl_motor_guard_cfg(&cal);
    TEST_ASSERT_EQUAL_MEMORY(&mg0, &c.mguard_cfg, sizeof mg0);
    cal.speed_plaus_hz = 0.7f;
    cal.sensor_stuck_s = 0.08f;
    cal.heater_fail_K = 4.5f;
    cal.sched_hyst_hz = 0.3f;
    TEST_ASSERT_EQUAL_INT64(0, ctrl_set_calib(&c, &cal));
    const motor_guard_cfg_t mg = ctrl_motor_guard_cfg(&cal);
    const heater_guard_cfg_t hg = ctrl_heater_guard_cfg(&cal);
    const sensor_guard_cfg_t sg = ctrl_sensor_guard_cfg(&cal);
    const tsched_cfg_t sc = ctrl_sched_cfg(&cal);
    TEST_ASSERT_EQUAL_MEMORY(&mg, &c.mguard_cfg, sizeof mg);
    TEST_ASSERT_EQUAL_MEMORY(&hg, &c.hguard_cfg, sizeof hg);
    TEST_ASSERT_EQUAL_MEMORY(&sg, &c.sguard_cfg, sizeof sg);
    TEST_ASSERT_EQUAL_MEMORY(&sc, &c.sched_cfg, sizeof sc);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.7f, c.mguard_cfg.plaus_hz);
    ctrl_calib_t bad = cal;
    bad.speed_plaus_hz = NAN;
    TEST_ASSERT_EQUAL_INT64(-RIG_EINVAL, ctrl_set_calib(&c, &bad));
    TEST_ASSERT_EQUAL_INT64(-RIG_EINVAL, ctrl_set_calib(&c, NULL));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.7f, c.cal.speed_plaus_hz);
    TEST_ASSERT_EQUAL_MEMORY(&mg, &c.mguard_cfg, sizeof mg);
}

/* Uptime: the sum of the accepted dt in whole microseconds; ctrl_uptime_ms divides it by 1000
 * without a 64-bit library division (it runs every tick), exact over the whole 64-bit range
 * and modulo 2^32 ms. */
static void test_uptime_ms_exact_over_64_bits(void)
{
    ctrl_calib_t cal;
    ctrl_calib_default(&cal);
    static ctrl_t c;
    TEST_ASSERT_EQUAL_INT64(0, ctrl_init(&c, &cal));
    ctrl_inputs_t in = {0};
    ctrl_outputs_t out;
    ctrl_step(&c, &in, 0.001f, &out);
    ctrl_step(&c, &in, 0.0004996f, &out); /* 499.6 us -> 500 us */
    ctrl_step(&c, &in, 1.0f, &out);
    TEST_ASSERT_EQUAL_INT64(1001500, c.uptime_us);
    TEST_ASSERT_EQUAL_INT64(1001, ctrl_uptime_ms(&c));
    ctrl_step(&c, &in, 2.0f, &out); /* refused: > 1 s */
    TEST_ASSERT_EQUAL_INT64(1001500, c.uptime_us);
    static const uint64_t edges[] = {0u,
                                     999u,
                                     1000u,
                                     1999u,
                                     4294967295u,
                                     4294967296u,
                                     UINT64_MAX,
                                     UINT64_MAX - 999u,
                                     1000u << 16,
                                     (1000u << 16) - 1u,
                                     0x0123456789ABCDEFu};
    for (size_t i = 0; i < sizeof edges / sizeof edges[0]; ++i) {
        c.uptime_us = edges[i];
        TEST_ASSERT_EQUAL_INT64((uint32_t)(edges[i] / 1000u), ctrl_uptime_ms(&c));
    }
    uint64_t x = 0x9E3779B97F4A7C15u;
    for (int i = 0; i < 10000; ++i) {
        x = x * 6364136223846793005u + 1442695040888963407u;
        c.uptime_us = x >> (i % 64);
        TEST_ASSERT_EQUAL_INT64((uint32_t)(c.uptime_us / 1000u), ctrl_uptime_ms(&c));
    }
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_boot_idle_run);
    RUN_TEST(test_fault_zeroes_outputs_same_step);
    RUN_TEST(test_each_fault_cause);
    RUN_TEST(test_can_errors_leak_below_threshold);
    RUN_TEST(test_vibration_limit);
    RUN_TEST(test_nan_inputs_held_out);
    RUN_TEST(test_commands_validated);
    RUN_TEST(test_calibration_checked);
    RUN_TEST(test_calibration_check_covers_the_modules);
    RUN_TEST(test_set_calib_derives_the_guard_configurations);
    RUN_TEST(test_uptime_ms_exact_over_64_bits);
    return UNITY_END();
}
