/* Unit tests of firmware/flat/rig_flat: the flat step API gives exactly ctrl_step's results,
 * applies sequence-numbered events once, takes calibration changes between steps (refusing a
 * bad set as a whole), transfers the set-point schedule from its input array, and never puts a
 * NaN into its outputs. */
#include <errno.h>
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "unity.h"

#include "rig_flat.h"
#include "whirl.h"

static union {
    uint64_t align;
    uint32_t w[RIG_FLAT_STATE_WORDS + 1u];
} mem;
static uint32_t *const state = mem.w;

/* the rig around the controller: a first-order motor (24 V -> 12 Hz, 0.2 s) and chambers as
 * the plant's (C 40 J/K, G 5 W/K to 25 degC, 450 W through a 0.3 s delay, 0.4 s thermocouple
 * lag: what the heater guard expects of a sound chamber) whose readings flicker by 0.01 degC */
#define HEAT_DELAY 300 /* [ms] */
typedef struct {
    float air[2], tc[2];
    float line[2][HEAT_DELAY];
    float motor_hz;
    float pos;
    uint32_t k;
    uint32_t encoder;
    float sensors[RIG_FLAT_N_SENSORS];
    uint8_t flags[RIG_FLAT_N_FLAGS];
    float command[RIG_FLAT_N_COMMAND];
    float schedule[RIG_FLAT_N_SCHEDULE];
    float params[RIG_FLAT_N_PARAMS];
    uint32_t params_u32[RIG_FLAT_N_PARAMS_U32];
    float out[RIG_FLAT_N_OUT];
    uint32_t status[RIG_FLAT_N_STATUS];
} rig_t;

static rig_t r;

static void rig_init(void)
{
    memset(&r, 0, sizeof r);
    rig_flat_default_params(r.params, r.params_u32);
    r.flags[RIG_FLAT_FLAG_SENSORS_FRESH] = 1u;
    r.flags[RIG_FLAT_FLAG_THERMO_FRESH] = 1u;
    r.flags[RIG_FLAT_FLAG_PLANT_ALIVE] = 1u;
    TEST_ASSERT_EQUAL_INT64(0, rig_flat_init(state, r.params, r.params_u32));
}

static void rig_inputs(void)
{
    r.motor_hz += (0.5f * r.out[RIG_FLAT_OUT_MOTOR_V] - r.motor_hz) * (0.001f / 0.2f);
    r.pos += r.motor_hz * 2000.0f * 0.001f;
    const float whole = floorf(r.pos);
    r.encoder += (uint32_t)(int32_t)whole;
    r.pos -= whole;
    r.flags[RIG_FLAT_FLAG_ENC_NEW] = 1u;
    r.flags[RIG_FLAT_FLAG_ACCEL_NEW] = 1u;
    const whirl_t wh = whirl(r.encoder); /* the rotor's probes and accelerometers */
    r.sensors[RIG_FLAT_SENSOR_PROBE_X_M] = wh.probe_x_m;
    r.sensors[RIG_FLAT_SENSOR_PROBE_Y_M] = wh.probe_y_m;
    r.sensors[RIG_FLAT_SENSOR_ACCEL_X_M_S2] = wh.accel_x_m_s2;
    r.sensors[RIG_FLAT_SENSOR_ACCEL_Y_M_S2] = wh.accel_y_m_s2;
    r.flags[RIG_FLAT_FLAG_TC_NEW] = r.k % 10u == 0u;
    const float flicker = (r.k / 10u) % 2u ? 0.01f : 0.0f;
    const float duty[2] = {r.out[RIG_FLAT_OUT_HEATER_A], r.out[RIG_FLAT_OUT_HEATER_B]};
    for (int i = 0; i < 2; ++i) {
        if (r.k == 0u) {
            r.air[i] = r.tc[i] = 25.0f;
        }
        float *slot = &r.line[i][r.k % HEAT_DELAY];
        const float p = *slot;
        *slot = 450.0f * duty[i];
        r.air[i] += 0.001f * (p - 5.0f * (r.air[i] - 25.0f)) / 40.0f;
        r.tc[i] += 0.001f * (r.air[i] - r.tc[i]) / 0.4f;
    }
    r.sensors[RIG_FLAT_SENSOR_TC_A_DEGC] = r.tc[0] + flicker;
    r.sensors[RIG_FLAT_SENSOR_TC_B_DEGC] = r.tc[1] + flicker;
    ++r.k;
}

static void step(void)
{
    rig_inputs();
    rig_flat_step(state, r.encoder, r.sensors, r.flags, r.command, r.schedule, r.params,
                  r.params_u32, 0.001f, r.out, r.status);
}

static void steps(int n)
{
    for (int i = 0; i < n; ++i) {
        step();
    }
}

static void command(float seq, uint8_t request, float target_hz, float ramp_hz_s)
{
    r.command[RIG_FLAT_CMD_SEQ] = seq;
    r.command[RIG_FLAT_CMD_REQUEST] = (float)request;
    r.command[RIG_FLAT_CMD_TARGET_HZ] = target_hz;
    r.command[RIG_FLAT_CMD_RAMP_HZ_S] = ramp_hz_s;
}

static void run_at(float hz)
{
    rig_init();
    steps(300);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, r.status[RIG_FLAT_STATUS_STATE]);
    command(1.0f, CTRL_REQ_RUN, hz, 5.0f);
    steps(4000);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_RUN, r.status[RIG_FLAT_STATUS_STATE]);
}

static void test_parameters_names_and_init(void)
{
    /* the lengths firmware/PORTING.md's Legacy Code Tool definition spells out */
    TEST_ASSERT_EQUAL_INT64(640, RIG_FLAT_STATE_WORDS);
    TEST_ASSERT_EQUAL_INT64(6, RIG_FLAT_N_SENSORS);
    TEST_ASSERT_EQUAL_INT64(10, RIG_FLAT_N_FLAGS);
    TEST_ASSERT_EQUAL_INT64(9, RIG_FLAT_N_COMMAND);
    TEST_ASSERT_EQUAL_INT64(70, RIG_FLAT_N_SCHEDULE);
    TEST_ASSERT_EQUAL_INT64(46, RIG_FLAT_N_PARAMS);
    TEST_ASSERT_EQUAL_INT64(3, RIG_FLAT_N_PARAMS_U32);
    TEST_ASSERT_EQUAL_INT64(11, RIG_FLAT_N_OUT);
    TEST_ASSERT_EQUAL_INT64(10, RIG_FLAT_N_STATUS);
    ctrl_calib_t def;
    ctrl_calib_default(&def);
    float p[RIG_FLAT_N_PARAMS];
    uint32_t u[RIG_FLAT_N_PARAMS_U32];
    rig_flat_default_params(p, u);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, def.v_max_V, p[RIG_FLAT_PARAM_V_MAX_V]);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, def.chamber.kp_W_K, p[RIG_FLAT_PARAM_CH_KP_W_K]);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, def.sched_hyst_hz, p[RIG_FLAT_PARAM_SCHED_HYST_HZ]);
    TEST_ASSERT_EQUAL_INT64(def.fault_mask, u[RIG_FLAT_PARAMU_FAULT_MASK]);
    TEST_ASSERT_EQUAL_INT64(def.chamber.tc_bad_limit, u[RIG_FLAT_PARAMU_CH_TC_BAD_LIMIT]);
    /* every index has a name with a unit, and the list ends */
    for (size_t i = 0; i < RIG_FLAT_N_PARAMS + RIG_FLAT_N_PARAMS_U32; ++i) {
        TEST_ASSERT_NOT_NULL(rig_flat_param_name(i));
        TEST_ASSERT_NOT_NULL(strchr(rig_flat_param_name(i), '['));
    }
    TEST_ASSERT_NULL(rig_flat_param_name(RIG_FLAT_N_PARAMS + RIG_FLAT_N_PARAMS_U32));
    TEST_ASSERT_EQUAL_INT64(0, strcmp("v_max_V [V]", rig_flat_param_name(RIG_FLAT_PARAM_V_MAX_V)));
    /* a step on a state that was never initialised drives nothing */
    memset(&mem, 0, sizeof mem);
    memset(&r, 0, sizeof r);
    r.out[RIG_FLAT_OUT_MOTOR_V] = 5.0f;
    rig_flat_step(state, 0u, r.sensors, r.flags, r.command, r.schedule, NULL, NULL, 0.001f, r.out,
                  r.status);
    TEST_ASSERT_EQUAL_INT64(RIG_FLAT_NOT_INITIALISED, r.status[RIG_FLAT_STATUS_STATE]);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, r.out[RIG_FLAT_OUT_MOTOR_V]);
    /* misaligned or missing state, bad calibration */
    TEST_ASSERT_EQUAL_INT64(-EINVAL, rig_flat_init(mem.w + 1, NULL, NULL));
    TEST_ASSERT_EQUAL_INT64(-EINVAL, rig_flat_init(NULL, NULL, NULL));
    p[RIG_FLAT_PARAM_V_MAX_V] = NAN;
    TEST_ASSERT_EQUAL_INT64(-EINVAL, rig_flat_init(state, p, NULL));
    TEST_ASSERT_EQUAL_INT64(0, rig_flat_init(state, NULL, NULL));
}

/* The same inputs give bit for bit the outputs of ctrl_step on a ctrl_t of its own. */
static void test_same_results_as_ctrl_step(void)
{
    rig_init();
    static ctrl_t c;
    ctrl_calib_t cal;
    ctrl_calib_default(&cal);
    TEST_ASSERT_EQUAL_INT64(0, ctrl_init(&c, &cal));
    ctrl_inputs_t in = {.sensors_fresh = true, .thermo_fresh = true, .plant_alive = true};
    for (int k = 0; k < 5000; ++k) {
        if (k == 400) {
            command(1.0f, CTRL_REQ_RUN, 6.0f, 3.0f);
            in.cmd_new = true;
            in.cmd_request = CTRL_REQ_RUN;
            in.cmd_target_hz = 6.0f;
            in.cmd_ramp_hz_s = 3.0f;
        }
        if (k == 2500) {
            r.command[RIG_FLAT_CMD_SP_SEQ] = 1.0f;
            r.command[RIG_FLAT_CMD_SP_ENABLE_A] = 1.0f;
            r.command[RIG_FLAT_CMD_SP_TREF_A_DEGC] = 45.0f;
            in.sp_new = true;
            in.sp_enable[0] = true;
            in.sp_tref_degc[0] = 45.0f;
        }
        step();
        in.encoder_count = r.encoder;
        in.enc_new = in.accel_new = true;
        in.probe_x_m = r.sensors[RIG_FLAT_SENSOR_PROBE_X_M];
        in.probe_y_m = r.sensors[RIG_FLAT_SENSOR_PROBE_Y_M];
        in.accel_x_m_s2 = r.sensors[RIG_FLAT_SENSOR_ACCEL_X_M_S2];
        in.accel_y_m_s2 = r.sensors[RIG_FLAT_SENSOR_ACCEL_Y_M_S2];
        in.tc_new = r.flags[RIG_FLAT_FLAG_TC_NEW] != 0u;
        in.tc_degc[0] = r.sensors[RIG_FLAT_SENSOR_TC_A_DEGC];
        in.tc_degc[1] = r.sensors[RIG_FLAT_SENSOR_TC_B_DEGC];
        ctrl_outputs_t o;
        ctrl_step(&c, &in, 0.001f, &o);
        in.cmd_new = false;
        in.sp_new = false;
        const float v = o.drive_enable ? o.motor_voltage_V : 0.0f;
        TEST_ASSERT_EQUAL_MEMORY(&v, &r.out[RIG_FLAT_OUT_MOTOR_V], sizeof v);
        TEST_ASSERT_EQUAL_MEMORY(&o.heater_duty[0], &r.out[RIG_FLAT_OUT_HEATER_A], sizeof v);
        TEST_ASSERT_EQUAL_MEMORY(&c.speed_hz, &r.out[RIG_FLAT_OUT_SPEED_EST_HZ], sizeof v);
        TEST_ASSERT_EQUAL_INT64(c.sup.state, r.status[RIG_FLAT_STATUS_STATE]);
        TEST_ASSERT_EQUAL_INT64(c.sup.faults, r.status[RIG_FLAT_STATUS_FAULTS]);
    }
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_RUN, r.status[RIG_FLAT_STATUS_STATE]);
    TEST_ASSERT_FLOAT_WITHIN(0.05f, 6.0f, r.out[RIG_FLAT_OUT_SPEED_EST_HZ]);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 45.0f, r.out[RIG_FLAT_OUT_TSET_A_DEGC]);
    TEST_ASSERT_TRUE(r.out[RIG_FLAT_OUT_HEATER_A] > 0.0f);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 1.0f, r.out[RIG_FLAT_OUT_DRIVE_ENABLE]);
}

static void test_events_by_sequence_number(void)
{
    run_at(3.0f);
    /* an e-stop, then a CLEAR held for many steps: applied once, refused while asserted */
    r.flags[RIG_FLAT_FLAG_ESTOP] = 1u;
    step();
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, r.status[RIG_FLAT_STATUS_STATE]);
    TEST_ASSERT_TRUE((r.status[RIG_FLAT_STATUS_FAULTS] & CTRL_F_ESTOP) != 0u);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, r.out[RIG_FLAT_OUT_MOTOR_V]);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, r.out[RIG_FLAT_OUT_DRIVE_ENABLE]);
    command(2.0f, CTRL_REQ_CLEAR_FAULTS, 0.0f, 0.0f);
    steps(10);
    r.flags[RIG_FLAT_FLAG_ESTOP] = 0u;
    steps(10); /* the cause is gone, but the held CLEAR was used up while it was present */
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, r.status[RIG_FLAT_STATUS_STATE]);
    r.command[RIG_FLAT_CMD_SEQ] = NAN; /* not a number: not a change */
    steps(2);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, r.status[RIG_FLAT_STATUS_STATE]);
    r.command[RIG_FLAT_CMD_SEQ] = 3.0f;
    step();
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, r.status[RIG_FLAT_STATUS_STATE]);
    /* a refused command counts */
    const uint32_t rejected = r.status[RIG_FLAT_STATUS_CMD_REJECTED];
    command(4.0f, CTRL_REQ_RUN, 500.0f, 1.0f);
    step();
    TEST_ASSERT_EQUAL_INT64(rejected + 1u, r.status[RIG_FLAT_STATUS_CMD_REJECTED]);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, r.status[RIG_FLAT_STATUS_STATE]);
}

static void test_calibration_between_steps(void)
{
    run_at(8.0f);
    TEST_ASSERT_TRUE(r.out[RIG_FLAT_OUT_MOTOR_V] > 2.0f);
    r.params[RIG_FLAT_PARAM_V_MAX_V] = 1.0f;
    step();
    TEST_ASSERT_TRUE(r.out[RIG_FLAT_OUT_MOTOR_V] <= 1.0f);
    TEST_ASSERT_EQUAL_INT64(1, r.status[RIG_FLAT_STATUS_PARAM_OK]);
    /* a bad set is refused as a whole: the limit of 1 V stays, and so does the other change */
    r.params[RIG_FLAT_PARAM_SPEED_KP_V_HZ] = 3.0f;
    r.params[RIG_FLAT_PARAM_CH_KP_W_K] = NAN;
    steps(5);
    TEST_ASSERT_EQUAL_INT64(0, r.status[RIG_FLAT_STATUS_PARAM_OK]);
    TEST_ASSERT_EQUAL_INT64(1, r.status[RIG_FLAT_STATUS_PARAM_REJECTED]); /* once, not per step */
    TEST_ASSERT_TRUE(r.out[RIG_FLAT_OUT_MOTOR_V] <= 1.0f);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_RUN, r.status[RIG_FLAT_STATUS_STATE]);
    r.params[RIG_FLAT_PARAM_CH_KP_W_K] = 30.0f;
    r.params[RIG_FLAT_PARAM_V_MAX_V] = 24.0f;
    steps(6000);
    TEST_ASSERT_EQUAL_INT64(1, r.status[RIG_FLAT_STATUS_PARAM_OK]);
    TEST_ASSERT_FLOAT_WITHIN(0.1f, 8.0f, r.out[RIG_FLAT_OUT_SPEED_EST_HZ]);
    /* the integer parameters: masking a fault makes it a warning */
    r.params_u32[RIG_FLAT_PARAMU_FAULT_MASK] &= ~(uint32_t)CTRL_F_SENSOR_STALE;
    r.flags[RIG_FLAT_FLAG_SENSORS_FRESH] = 0u;
    steps(3);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_RUN, r.status[RIG_FLAT_STATUS_STATE]);
    TEST_ASSERT_TRUE((r.status[RIG_FLAT_STATUS_WARNINGS] & CTRL_F_SENSOR_STALE) != 0u);
}

static void table(int count_at, int hz_at, int degc_at, int n, const float *hz, const float *degc)
{
    r.schedule[count_at] = (float)n;
    for (int i = 0; i < n; ++i) {
        r.schedule[hz_at + i] = hz[i];
        r.schedule[degc_at + i] = degc[i];
    }
}

static void test_schedule_from_the_input(void)
{
    run_at(5.0f);
    static const float hz[3] = {0.0f, 2.0f, 4.0f};
    static const float degc[3] = {30.0f, 40.0f, 60.0f};
    table(RIG_FLAT_SCHED_STEADY_COUNT, RIG_FLAT_SCHED_STEADY_HZ, RIG_FLAT_SCHED_STEADY_DEGC, 3, hz,
          degc);
    table(RIG_FLAT_SCHED_RAMP_COUNT, RIG_FLAT_SCHED_RAMP_HZ, RIG_FLAT_SCHED_RAMP_DEGC, 2, hz, degc);
    r.schedule[RIG_FLAT_SCHED_ON] = 1.0f;
    r.schedule[RIG_FLAT_SCHED_FOLLOW_A] = 1.0f;
    r.schedule[RIG_FLAT_SCHED_SEQ] = 1.0f;
    steps(5);
    TEST_ASSERT_EQUAL_INT64(1, r.status[RIG_FLAT_STATUS_SCHED_ON]);
    TEST_ASSERT_EQUAL_INT64(TSCHED_E_NONE, r.status[RIG_FLAT_STATUS_SCHED_ERROR]);
    /* 5 Hz steady: the steady table's entry from 4 Hz */
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 60.0f, r.out[RIG_FLAT_OUT_SCHED_SETPOINT_DEGC]);
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 60.0f, r.out[RIG_FLAT_OUT_TSET_A_DEGC]);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, r.out[RIG_FLAT_OUT_HEATER_B]); /* B does not follow */
    /* a table whose speeds do not increase is refused, the schedule is off */
    static const float bad_hz[3] = {0.0f, 4.0f, 2.0f};
    table(RIG_FLAT_SCHED_STEADY_COUNT, RIG_FLAT_SCHED_STEADY_HZ, RIG_FLAT_SCHED_STEADY_DEGC, 3,
          bad_hz, degc);
    r.schedule[RIG_FLAT_SCHED_RAMP_COUNT] = 0.0f;
    r.schedule[RIG_FLAT_SCHED_SEQ] = 2.0f;
    step();
    TEST_ASSERT_EQUAL_INT64(TSCHED_E_ORDER, r.status[RIG_FLAT_STATUS_SCHED_ERROR]);
    TEST_ASSERT_EQUAL_INT64(0, r.status[RIG_FLAT_STATUS_SCHED_ON]);
    /* good again, then a host set-point turns it off */
    table(RIG_FLAT_SCHED_STEADY_COUNT, RIG_FLAT_SCHED_STEADY_HZ, RIG_FLAT_SCHED_STEADY_DEGC, 3, hz,
          degc);
    r.schedule[RIG_FLAT_SCHED_SEQ] = 3.0f;
    step();
    TEST_ASSERT_EQUAL_INT64(1, r.status[RIG_FLAT_STATUS_SCHED_ON]);
    r.command[RIG_FLAT_CMD_SP_SEQ] = 1.0f;
    r.command[RIG_FLAT_CMD_SP_ENABLE_A] = 1.0f;
    r.command[RIG_FLAT_CMD_SP_TREF_A_DEGC] = 35.0f;
    step();
    TEST_ASSERT_EQUAL_INT64(0, r.status[RIG_FLAT_STATUS_SCHED_ON]);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 35.0f, r.out[RIG_FLAT_OUT_TSET_A_DEGC]);
    /* more than 16 entries: refused by count */
    r.schedule[RIG_FLAT_SCHED_STEADY_COUNT] = 17.0f;
    r.schedule[RIG_FLAT_SCHED_SEQ] = 4.0f;
    step();
    TEST_ASSERT_EQUAL_INT64(TSCHED_E_COUNT, r.status[RIG_FLAT_STATUS_SCHED_ERROR]);
}

static void test_nan_never_reaches_an_output(void)
{
    run_at(3.0f);
    r.sensors[RIG_FLAT_SENSOR_PROBE_X_M] = NAN;
    r.sensors[RIG_FLAT_SENSOR_TC_A_DEGC] = INFINITY;
    for (int i = 0; i < 50; ++i) {
        rig_inputs();
        r.sensors[RIG_FLAT_SENSOR_PROBE_X_M] = NAN;
        r.sensors[RIG_FLAT_SENSOR_TC_A_DEGC] = INFINITY;
        rig_flat_step(state, r.encoder, r.sensors, r.flags, r.command, r.schedule, r.params,
                      r.params_u32, i % 2 ? NAN : 0.001f, r.out, r.status);
        for (int k = 0; k < RIG_FLAT_N_OUT; ++k) {
            TEST_ASSERT_TRUE(isfinite(r.out[k]));
        }
    }
    TEST_ASSERT_TRUE((r.status[RIG_FLAT_STATUS_CAUSES] & CTRL_F_INPUT_INVALID) != 0u ||
                     (r.status[RIG_FLAT_STATUS_FAULTS] & CTRL_F_INPUT_INVALID) != 0u);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_parameters_names_and_init);
    RUN_TEST(test_same_results_as_ctrl_step);
    RUN_TEST(test_events_by_sequence_number);
    RUN_TEST(test_calibration_between_steps);
    RUN_TEST(test_schedule_from_the_input);
    RUN_TEST(test_nan_never_reaches_an_output);
    return UNITY_END();
}
