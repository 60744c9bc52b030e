/* Unit tests of firmware/core/sensor_guard (probe and accelerometer plausibility) and of the
 * rotor's centre in ctrl_step (HOUSING). The sensors are a model of the rig's: the probes see
 * a rotor that whirls at the shaft speed about its centre (run-out of the magnets plus the
 * imbalance response, growing with the speed squared, capped near the resonances), the
 * accelerometers a housing that vibrates at the shaft speed; both with white noise and
 * quantised to the CAN frame's steps (0.5 um, 1/64 m/s^2). */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "unity.h"

#include "ctrl.h"
#include "sensor_guard.h"

#define TWO_PI  6.28318531f
#define PROBE_Q 0.5e-6f        /* [m] ProbeX/Y step */
#define ACCEL_Q (1.0f / 64.0f) /* [m/s^2] AccelX/Y step */

static sensor_guard_cfg_t cfg(void)
{
    ctrl_calib_t k;
    ctrl_calib_default(&k);
    return ctrl_sensor_guard_cfg(&k);
}

/* deterministic normal deviates (xorshift32 + Box-Muller, float32) */
static uint32_t rng = 12345u;
static float uniform(void)
{
    rng ^= rng << 13;
    rng ^= rng >> 17;
    rng ^= rng << 5;
    return ((float)(rng >> 8) + 0.5f) / 16777216.0f;
}
static float gauss(void)
{
    const float u = uniform();
    const float v = uniform();
    return sqrtf(-2.0f * logf(u)) * cosf(TWO_PI * v);
}

static float quant(float v, float q)
{
    return roundf(v / q) * q;
}

typedef struct {
    float hz;          /* [Hz] shaft speed */
    float theta;       /* [rev] shaft angle */
    float centre_m[2]; /* [m] rotor centre at the probes */
    float probe_m[2];  /* [m] last readings */
    float accel_m_s2[2];
} rotor_t;

/* one 1 ms sample of the model rotor */
static void rotor_ms(rotor_t *r)
{
    r->theta += r->hz * 1e-3f;
    r->theta -= floorf(r->theta);
    const float w = TWO_PI * r->hz;
    /* whirl radius at the probes: 12 um run-out + imbalance response, at most 0.4 mm */
    float radius = 12e-6f + 1.0e-6f * r->hz * r->hz;
    radius = radius > 0.4e-3f ? 0.4e-3f : radius;
    /* housing: 1.4 mm at most, 0.05 mm + imbalance below */
    float hous = 50e-6f + 8e-6f * r->hz * r->hz;
    hous = hous > 1.4e-3f ? 1.4e-3f : hous;
    const float c = cosf(TWO_PI * r->theta);
    const float s = sinf(TWO_PI * r->theta);
    r->probe_m[0] = quant(r->centre_m[0] + radius * c + 0.2e-6f * gauss(), PROBE_Q);
    r->probe_m[1] = quant(r->centre_m[1] + radius * s + 0.2e-6f * gauss(), PROBE_Q);
    r->accel_m_s2[0] = quant(-w * w * hous * c + 0.01f * gauss(), ACCEL_Q);
    r->accel_m_s2[1] = quant(-w * w * hous * s + 0.01f * gauss(), ACCEL_Q);
}

static uint32_t guard_ms(sensor_guard_t *g, const sensor_guard_cfg_t *c, const rotor_t *r)
{
    const sensor_guard_in_t in = {.probe_m = {r->probe_m[0], r->probe_m[1]},
                                  .probe_new = true,
                                  .accel_m_s2 = {r->accel_m_s2[0], r->accel_m_s2[1]},
                                  .accel_new = true,
                                  .speed_hz = r->hz};
    return sensor_guard_step(g, c, &in, 0.001f);
}

static void test_cfg_check(void)
{
    sensor_guard_cfg_t c = cfg();
    TEST_ASSERT_EQUAL_INT(0, sensor_guard_cfg_check(&c));
    c.stuck_s = 0.0f;
    TEST_ASSERT_EQUAL_INT(-RIG_EINVAL, sensor_guard_cfg_check(&c));
    c = cfg();
    c.probe_acc_max_m_s2 = NAN;
    TEST_ASSERT_EQUAL_INT(-RIG_EINVAL, sensor_guard_cfg_check(&c));
    c = cfg();
    c.accel_mean_tau_s = -0.1f;
    TEST_ASSERT_EQUAL_INT(-RIG_EINVAL, sensor_guard_cfg_check(&c));
}

/* At rest (quiet, even frozen-looking readings), then a ramp 0 -> 24 Hz at 2 Hz/s and back:
 * no cause. */
static void test_sound_sensors_at_rest_and_on_a_ramp(void)
{
    const sensor_guard_cfg_t c = cfg();
    sensor_guard_t g;
    sensor_guard_init(&g);
    rotor_t r = {0};
    for (int k = 0; k < 2000; ++k) { /* at rest: a probe without noise would read one value */
        const sensor_guard_in_t in = {.probe_m = {12e-6f, 0.0f},
                                      .probe_new = true,
                                      .accel_m_s2 = {0.0f, 0.0f},
                                      .accel_new = true};
        TEST_ASSERT_EQUAL_UINT32(0u, sensor_guard_step(&g, &c, &in, 0.001f));
    }
    for (int k = 0; k < 24000; ++k) {
        r.hz = k < 12000 ? 2e-3f * (float)k : 24.0f - 2e-3f * (float)(k - 12000);
        rotor_ms(&r);
        TEST_ASSERT_EQUAL_UINT32(0u, guard_ms(&g, &c, &r));
    }
}

/* 13 Hz, then the probes freeze: PROBE at stuck_s (50 ms); the same frozen readings at rest
 * are no fault (the check is armed from stuck_min_hz). */
static void test_frozen_probe_at_speed_not_at_rest(void)
{
    const sensor_guard_cfg_t c = cfg();
    sensor_guard_t g;
    sensor_guard_init(&g);
    rotor_t r = {.hz = 13.0f};
    for (int k = 0; k < 1000; ++k) {
        rotor_ms(&r);
        TEST_ASSERT_EQUAL_UINT32(0u, guard_ms(&g, &c, &r));
    }
    const float frozen[2] = {r.probe_m[0], r.probe_m[1]};
    int caught = -1;
    for (int k = 1; k <= 100 && caught < 0; ++k) {
        rotor_ms(&r);
        r.probe_m[0] = frozen[0];
        r.probe_m[1] = frozen[1];
        caught = guard_ms(&g, &c, &r) != 0u ? k : -1;
    }
    TEST_ASSERT_EQUAL_INT(50, caught);
    TEST_ASSERT_EQUAL_UINT32(SENSOR_GUARD_C_PROBE, g.causes);
    /* the cause stays while frozen */
    rotor_ms(&r);
    r.probe_m[0] = frozen[0];
    r.probe_m[1] = frozen[1];
    TEST_ASSERT_EQUAL_UINT32(SENSOR_GUARD_C_PROBE, guard_ms(&g, &c, &r));
    /* below stuck_min_hz the same reading is a rotor at rest */
    r.hz = 1.9f;
    for (int k = 0; k < 1000; ++k) {
        rotor_ms(&r);
        r.probe_m[0] = frozen[0];
        r.probe_m[1] = frozen[1];
        (void)guard_ms(&g, &c, &r);
    }
    TEST_ASSERT_EQUAL_UINT32(0u, g.causes);
}

/* A 0.5 mm offset appears in one sample: PROBE in that step (the rotor cannot move so);
 * the cause is the jump's step only. */
static void test_probe_offset_is_a_jump(void)
{
    const sensor_guard_cfg_t c = cfg();
    sensor_guard_t g;
    sensor_guard_init(&g);
    rotor_t r = {.hz = 13.0f};
    for (int k = 0; k < 500; ++k) {
        rotor_ms(&r);
        TEST_ASSERT_EQUAL_UINT32(0u, guard_ms(&g, &c, &r));
    }
    rotor_ms(&r);
    r.probe_m[0] += 0.5e-3f;
    TEST_ASSERT_EQUAL_UINT32(SENSOR_GUARD_C_PROBE, guard_ms(&g, &c, &r));
    /* a step of 0.25 mm is below the jump limit (300 m/s^2 = 0.3 mm in one sample): the
     * rotor's centre (HOUSING, ctrl) takes such offsets */
    sensor_guard_init(&g);
    r.centre_m[0] = 0.0f;
    for (int k = 0; k < 200; ++k) {
        rotor_ms(&r);
        (void)guard_ms(&g, &c, &r);
    }
    r.centre_m[0] = 0.25e-3f;
    for (int k = 0; k < 200; ++k) {
        rotor_ms(&r);
        TEST_ASSERT_EQUAL_UINT32(0u, guard_ms(&g, &c, &r));
    }
}

/* The probe at its range end: PROBE after range_s, also without a jump (a slow drift). */
static void test_probe_at_range_end(void)
{
    const sensor_guard_cfg_t c = cfg();
    sensor_guard_t g;
    sensor_guard_init(&g);
    int caught = -1;
    for (int k = 0; k < 400 && caught < 0; ++k) {
        const float p = quant(0.9e-3f + 0.5e-6f * (float)k, PROBE_Q); /* 0.5 mm/s */
        const float v = p > 1.0e-3f ? 1.0e-3f : p;                    /* clipped */
        const sensor_guard_in_t in = {.probe_m = {v, 0.0f}, .probe_new = true};
        caught = sensor_guard_step(&g, &c, &in, 0.001f) != 0u ? k : -1;
    }
    TEST_ASSERT_EQUAL_INT(201, caught); /* 1 mm at k = 200, range_s = 2 samples */
    TEST_ASSERT_EQUAL_UINT32(SENSOR_GUARD_C_PROBE, g.causes);
}

/* Accelerometer offsets: 20 m/s^2 is caught within ~30 ms by the mean (the housing vibrating
 * at 10 m/s^2 is not), 2 m/s^2 is not (below accel_mean_max_m_s2). */
static void test_accel_offset(void)
{
    const sensor_guard_cfg_t c = cfg();
    for (int pass = 0; pass < 2; ++pass) {
        sensor_guard_t g;
        sensor_guard_init(&g);
        rotor_t r = {.hz = 13.0f};
        for (int k = 0; k < 1000; ++k) {
            rotor_ms(&r);
            TEST_ASSERT_EQUAL_UINT32(0u, guard_ms(&g, &c, &r));
        }
        const float off = pass == 0 ? 20.0f : 2.0f;
        int caught = -1;
        for (int k = 1; k <= 1000 && caught < 0; ++k) {
            rotor_ms(&r);
            r.accel_m_s2[0] += off;
            caught = guard_ms(&g, &c, &r) != 0u ? k : -1;
        }
        if (pass == 0) {
            /* 20 (1 - exp(-t / 0.1 s)) = 5 m/s^2 at 29 ms, +/- the vibration's ripple */
            TEST_ASSERT_INT_WITHIN(8, 29, caught);
            TEST_ASSERT_EQUAL_UINT32(SENSOR_GUARD_C_ACCEL, g.causes);
        } else {
            TEST_ASSERT_EQUAL_INT(-1, caught);
        }
    }
}

/* A frozen accelerometer at speed: ACCEL at stuck_s. */
static void test_frozen_accel(void)
{
    const sensor_guard_cfg_t c = cfg();
    sensor_guard_t g;
    sensor_guard_init(&g);
    rotor_t r = {.hz = 13.0f};
    for (int k = 0; k < 1000; ++k) {
        rotor_ms(&r);
        TEST_ASSERT_EQUAL_UINT32(0u, guard_ms(&g, &c, &r));
    }
    r.theta = 0.25f; /* frozen where the reading is near 0 (the mean stays small) */
    rotor_ms(&r);
    TEST_ASSERT_EQUAL_UINT32(0u, guard_ms(&g, &c, &r));
    const float frozen[2] = {r.accel_m_s2[0], r.accel_m_s2[1]};
    int caught = -1;
    for (int k = 1; k <= 100 && caught < 0; ++k) {
        rotor_ms(&r);
        r.accel_m_s2[0] = frozen[0];
        r.accel_m_s2[1] = frozen[1];
        caught = guard_ms(&g, &c, &r) != 0u ? k : -1;
    }
    TEST_ASSERT_EQUAL_INT(50, caught);
    TEST_ASSERT_EQUAL_UINT32(SENSOR_GUARD_C_ACCEL, g.causes);
}

/* Lost samples (no fresh frame for a step) keep the verdict and are no jump; a non-finite
 * sample restarts the jump history. */
static void test_gaps_and_nonfinite(void)
{
    const sensor_guard_cfg_t c = cfg();
    sensor_guard_t g;
    sensor_guard_init(&g);
    rotor_t r = {.hz = 20.0f};
    for (int k = 0; k < 3000; ++k) {
        rotor_ms(&r);
        if (k % 3 == 1) {
            continue; /* every third sample lost */
        }
        TEST_ASSERT_EQUAL_UINT32(0u, guard_ms(&g, &c, &r));
    }
    rotor_ms(&r);
    r.probe_m[1] = NAN;
    TEST_ASSERT_EQUAL_UINT32(0u, guard_ms(&g, &c, &r));
    for (int k = 0; k < 100; ++k) {
        rotor_ms(&r);
        TEST_ASSERT_EQUAL_UINT32(0u, guard_ms(&g, &c, &r));
    }
    /* a jump, then a step without a sample: the cause is kept until the next sample */
    rotor_ms(&r);
    r.probe_m[1] += 0.6e-3f;
    TEST_ASSERT_EQUAL_UINT32(SENSOR_GUARD_C_PROBE, guard_ms(&g, &c, &r));
    const sensor_guard_in_t none = {.speed_hz = 20.0f};
    TEST_ASSERT_EQUAL_UINT32(SENSOR_GUARD_C_PROBE, sensor_guard_step(&g, &c, &none, 0.001f));
}

/* A sample after a long gap (the first after steps without frames, e.g. a lockstep board's
 * watchdog steps before the plant starts, or a burst of lost frames) is judged on its value:
 * half of a 5 ms gap is more than the 2 ms range-end time, but nothing is at the range end. */
static void test_long_gap_is_no_range_end(void)
{
    const sensor_guard_cfg_t c = cfg();
    sensor_guard_t g;
    sensor_guard_init(&g);
    const sensor_guard_in_t none = {.speed_hz = 0.0f};
    for (int k = 0; k < 5; ++k) {
        TEST_ASSERT_EQUAL_UINT32(0u, sensor_guard_step(&g, &c, &none, 0.001f));
    }
    rotor_t r = {.hz = 0.0f};
    rotor_ms(&r);
    TEST_ASSERT_EQUAL_UINT32(0u, guard_ms(&g, &c, &r));
    for (int k = 0; k < 10; ++k) {
        TEST_ASSERT_EQUAL_UINT32(0u, sensor_guard_step(&g, &c, &none, 0.001f));
    }
    rotor_ms(&r);
    TEST_ASSERT_EQUAL_UINT32(0u, guard_ms(&g, &c, &r));
}

/* ---- in ctrl_step: the fault bits, FAULT, sticky, CLEAR refused while the cause lasts */

typedef struct {
    ctrl_t c;
    ctrl_inputs_t in;
    ctrl_outputs_t out;
    rotor_t r;
    double pos;      /* [counts] */
    bool freeze_x;   /* probe X reads frozen_x */
    float frozen_x;  /* [m] */
    float accel_add; /* [m/s^2] offset on accelerometer Y */
    int k;
} rig_t;

static void rig_step(rig_t *g)
{
    g->r.hz = g->c.ramp.out;
    rotor_ms(&g->r);
    g->pos += (double)g->r.hz * 2.0; /* 2000 counts/rev, 1 ms */
    g->in.encoder_count = (uint32_t)(int64_t)floor(g->pos);
    g->in.enc_new = g->in.accel_new = true;
    g->in.probe_x_m = g->freeze_x ? g->frozen_x : g->r.probe_m[0];
    g->in.probe_y_m = g->r.probe_m[1];
    g->in.accel_x_m_s2 = g->r.accel_m_s2[0];
    g->in.accel_y_m_s2 = g->r.accel_m_s2[1] + g->accel_add;
    g->in.tc_new = (g->k % 10) == 0;
    g->in.tc_degc[0] = g->in.tc_degc[1] = 25.0f + ((g->k / 10) % 2 != 0 ? 0.01f : 0.0f);
    ctrl_step(&g->c, &g->in, 0.001f, &g->out);
    g->in.cmd_new = false;
    ++g->k;
}

static void rig_steps(rig_t *g, int n)
{
    for (int i = 0; i < n; ++i) {
        rig_step(g);
    }
}

static void rig_request(rig_t *g, uint8_t req, float hz, float rate)
{
    g->in.cmd_new = true;
    g->in.cmd_request = req;
    g->in.cmd_target_hz = hz;
    g->in.cmd_ramp_hz_s = rate;
}

static void rig_run_13hz(rig_t *g)
{
    memset(g, 0, sizeof *g);
    ctrl_calib_t cal;
    ctrl_calib_default(&cal);
    /* no chamber or motor physics here (test_fw_heater_guard.c, test_fw_guard_ctrl.c) */
    cal.heater_fail_K = cal.heater_stuck_K = cal.chamber_xcheck_K = 1.0e6f;
    TEST_ASSERT_EQUAL_INT64(0, ctrl_init(&g->c, &cal));
    g->in.sensors_fresh = g->in.thermo_fresh = g->in.plant_alive = true;
    g->pos = 1.0e6;
    rig_steps(g, 200);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, g->c.sup.state);
    rig_request(g, CTRL_REQ_RUN, 13.0f, 4.0f);
    rig_steps(g, 5000);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_RUN, g->c.sup.state);
    TEST_ASSERT_EQUAL_UINT32(0u, g->c.sup.faults | g->c.sup.warnings);
}

/* The housing shifts the rotor's centre by 0.2 mm (a broken spring; no jump): HOUSING at
 * the end of the revolution that shows it, FAULT, CLEAR refused while it lasts. */
static void test_housing_shift_faults_until_back(void)
{
    static rig_t g;
    rig_run_13hz(&g);
    int caught = -1;
    for (int k = 1; k <= 400 && caught < 0; ++k) {
        g.r.centre_m[0] = k < 20 ? -0.01e-3f * (float)k : -0.2e-3f; /* 0.2 mm in 20 ms */
        rig_step(&g);
        caught = (g.c.sup.faults & CTRL_F_HOUSING) != 0u ? k : -1;
    }
    TEST_ASSERT_TRUE(caught > 0 && caught <= 2 * 77 + 1); /* two revolutions at 13 Hz */
    TEST_ASSERT_EQUAL_UINT32(CTRL_F_HOUSING, g.c.sup.faults);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, g.c.sup.state);
    TEST_ASSERT_FALSE(g.out.drive_enable);
    TEST_ASSERT_EQUAL_FLOAT(0.0f, g.out.motor_voltage_V);
    rig_steps(&g, 3000); /* at rest now (the drive is off; this rig's shaft follows ramp.out) */
    rig_request(&g, CTRL_REQ_CLEAR_FAULTS, 0.0f, 0.0f);
    rig_step(&g);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, g.c.sup.state); /* still off centre */
    g.r.centre_m[0] = 0.0f;
    rig_steps(&g, 4100); /* at rest a window closes every 2 s: the next whole one is clean */
    rig_request(&g, CTRL_REQ_CLEAR_FAULTS, 0.0f, 0.0f);
    rig_step(&g);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, g.c.sup.state);
}

/* Chamber A 40 K warmer than B moves the housing along the diagonal: the centre shifts by
 * (0.12, 0.09) mm (the plant at 70/30 degC), no HOUSING; a broken Y spring (0.19 mm in Y
 * alone) is HOUSING. */
static void test_thermal_diagonal_is_no_housing_fault(void)
{
    static rig_t g;
    rig_run_13hz(&g);
    for (int k = 0; k < 20000; ++k) { /* 20 s: the springs warm with a 1.7 s lag */
        const float f = k < 5000 ? (float)k / 5000.0f : 1.0f;
        g.r.centre_m[0] = 0.12e-3f * f;
        g.r.centre_m[1] = 0.12e-3f / 1.33f * f;
        rig_step(&g);
    }
    TEST_ASSERT_EQUAL_UINT32(0u, g.c.sup.faults | g.c.sup.warnings);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_RUN, g.c.sup.state);
    int caught = -1;
    for (int k = 1; k <= 400 && caught < 0; ++k) {
        g.r.centre_m[1] = 0.12e-3f / 1.33f - (k < 20 ? 0.0096e-3f * (float)k : 0.19e-3f);
        rig_step(&g);
        caught = (g.c.sup.faults & CTRL_F_HOUSING) != 0u ? k : -1;
    }
    TEST_ASSERT_TRUE(caught > 0 && caught <= 2 * 77 + 1);
}

/* A frozen probe and an accelerometer offset through ctrl_step: their bits, FAULT in the
 * same step, CLEAR refused while the accelerometer still reads off. */
static void test_plausibility_bits_in_ctrl(void)
{
    static rig_t g;
    rig_run_13hz(&g);
    g.freeze_x = true;
    g.frozen_x = g.r.probe_m[0];
    int k = 0;
    while ((g.c.sup.faults & CTRL_F_PROBE_PLAUS) == 0u && k < 200) {
        rig_step(&g);
        ++k;
    }
    TEST_ASSERT_EQUAL_INT(50, k);
    TEST_ASSERT_EQUAL_UINT32(CTRL_F_PROBE_PLAUS, g.c.sup.faults);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, g.c.sup.state);
    TEST_ASSERT_FALSE(g.out.drive_enable);

    rig_run_13hz(&g);
    g.accel_add = 20.0f;
    int n = 0;
    while ((g.c.sup.faults & CTRL_F_ACCEL_PLAUS) == 0u && n < 200) {
        rig_step(&g);
        ++n;
    }
    TEST_ASSERT_INT_WITHIN(8, 29, n);
    TEST_ASSERT_EQUAL_UINT32(CTRL_F_ACCEL_PLAUS, g.c.sup.faults);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, g.c.sup.state);
    TEST_ASSERT_FALSE(g.out.drive_enable);
    TEST_ASSERT_EQUAL_FLOAT(0.0f, g.out.heater_duty[0]);
    const uint32_t refused = g.c.sup.clear_refused;
    rig_request(&g, CTRL_REQ_CLEAR_FAULTS, 0.0f, 0.0f);
    rig_step(&g); /* the offset is still there */
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, g.c.sup.state);
    TEST_ASSERT_EQUAL_UINT32(refused + 1u, g.c.sup.clear_refused);
    g.accel_add = 0.0f;
    rig_steps(&g, 1000);
    rig_request(&g, CTRL_REQ_CLEAR_FAULTS, 0.0f, 0.0f);
    rig_step(&g);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, g.c.sup.state);
}

void setUp(void) {}
void tearDown(void) {}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_cfg_check);
    RUN_TEST(test_long_gap_is_no_range_end);
    RUN_TEST(test_sound_sensors_at_rest_and_on_a_ramp);
    RUN_TEST(test_frozen_probe_at_speed_not_at_rest);
    RUN_TEST(test_probe_offset_is_a_jump);
    RUN_TEST(test_probe_at_range_end);
    RUN_TEST(test_accel_offset);
    RUN_TEST(test_frozen_accel);
    RUN_TEST(test_gaps_and_nonfinite);
    RUN_TEST(test_housing_shift_faults_until_back);
    RUN_TEST(test_thermal_diagonal_is_no_housing_fault);
    RUN_TEST(test_plausibility_bits_in_ctrl);
    return UNITY_END();
}
