/* Unit tests of hil_plant/node/node.c: the plant node's frame checks, tick logic and tx frames. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "unity.h"

#include "node.h"
#include "rig_e2e.h"
#include "rigcan.h"

static uint8_t g_alive_motor;
static uint8_t g_alive_heater;
static uint8_t g_alive_status;

static void motor_frame(uint8_t out[8], uint16_t tick, double volts, uint8_t enable)
{
    struct rigcan_ctrl_motor_t m;
    memset(&m, 0, sizeof m);
    m.tick = tick;
    m.drive_enable = enable;
    m.motor_voltage = (int16_t)lround(volts * 1000.0);
    TEST_ASSERT_EQUAL_INT64(8, rigcan_ctrl_motor_pack(out, &m, 8u));
    rig_e2e_protect(RIGCAN_CTRL_MOTOR_FRAME_ID, out, &g_alive_motor);
}

static void heater_frame(uint8_t out[8], uint16_t tick, uint16_t raw_a, uint16_t raw_b)
{
    struct rigcan_ctrl_heater_t h;
    memset(&h, 0, sizeof h);
    h.tick = tick;
    h.duty_a = raw_a;
    h.duty_b = raw_b;
    TEST_ASSERT_EQUAL_INT64(8, rigcan_ctrl_heater_pack(out, &h, 8u));
    rig_e2e_protect(RIGCAN_CTRL_HEATER_FRAME_ID, out, &g_alive_heater);
}

static void status_frame(uint8_t out[8], uint8_t state)
{
    struct rigcan_ctrl_status_t s;
    memset(&s, 0, sizeof s);
    s.state = state;
    TEST_ASSERT_EQUAL_INT64(8, rigcan_ctrl_status_pack(out, &s, 8u));
    rig_e2e_protect(RIGCAN_CTRL_STATUS_FRAME_ID, out, &g_alive_status);
}

static hil_node_t g_node;

static void setup_node(hil_node_mode_t mode, uint32_t lost_after)
{
    hil_node_cfg_t cfg = {.mode = mode, .lost_after_misses = lost_after};
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_OK, hil_node_init(&g_node, &cfg));
    g_alive_motor = g_alive_heater = g_alive_status = 0;
}

static int send_motor(uint16_t tick, double volts, uint8_t enable, uint32_t now_us)
{
    uint8_t d[8];
    motor_frame(d, tick, volts, enable);
    return hil_node_on_frame(&g_node, RIGCAN_CTRL_MOTOR_FRAME_ID, d, 8u, now_us);
}

static void test_init_rejects_bad_config(void)
{
    hil_node_cfg_t cfg = {.mode = HIL_NODE_LOCKSTEP, .lost_after_misses = 0};
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_EINVAL, hil_node_init(&g_node, &cfg));
    cfg.lost_after_misses = 1;
    cfg.mode = (hil_node_mode_t)7;
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_EINVAL, hil_node_init(&g_node, &cfg));
}

static void test_lockstep_accepts_command_for_current_tick(void)
{
    setup_node(HIL_NODE_LOCKSTEP, 3);
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_OK, send_motor(0, 12.5, 1, 100));
    TEST_ASSERT_TRUE(g_node.motor_this_tick);
    uint8_t d[8];
    heater_frame(d, 0, 2500, 10000);
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_OK,
                            hil_node_on_frame(&g_node, RIGCAN_CTRL_HEATER_FRAME_ID, d, 8u, 100));
    plant_actuators_t u;
    TEST_ASSERT_FALSE(hil_node_end_tick(&g_node, 200, &u));
    TEST_ASSERT_FLOAT_WITHIN(1e-3, 12.5, u.motor_voltage_V);
    TEST_ASSERT_FLOAT_WITHIN(1e-9, 0.25, u.heater_duty_a);
    TEST_ASSERT_FLOAT_WITHIN(1e-9, 1.0, u.heater_duty_b);
    TEST_ASSERT_EQUAL_INT64(1, g_node.tick);
}

static void test_drive_disable_means_zero_volts(void)
{
    setup_node(HIL_NODE_LOCKSTEP, 3);
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_OK, send_motor(0, 10.0, 0, 100));
    plant_actuators_t u;
    hil_node_end_tick(&g_node, 200, &u);
    TEST_ASSERT_FLOAT_WITHIN(0.0, 0.0, u.motor_voltage_V);
}

static void test_e2e_rejections_are_counted(void)
{
    setup_node(HIL_NODE_LOCKSTEP, 3);
    uint8_t d[8];
    motor_frame(d, 0, 5.0, 1);
    /* wrong DLC */
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_REJ_DLC,
                            hil_node_on_frame(&g_node, RIGCAN_CTRL_MOTOR_FRAME_ID, d, 7u, 1));
    /* bad CRC */
    uint8_t bad[8];
    memcpy(bad, d, 8);
    bad[0] ^= 0x5Au;
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_REJ_CRC,
                            hil_node_on_frame(&g_node, RIGCAN_CTRL_MOTOR_FRAME_ID, bad, 8u, 1));
    /* unknown ID */
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_REJ_UNKNOWN, hil_node_on_frame(&g_node, 0x7FFu, d, 8u, 1));
    /* the good one, then an exact replay: repeated counter */
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_OK,
                            hil_node_on_frame(&g_node, RIGCAN_CTRL_MOTOR_FRAME_ID, d, 8u, 2));
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_REJ_REPEAT,
                            hil_node_on_frame(&g_node, RIGCAN_CTRL_MOTOR_FRAME_ID, d, 8u, 3));
    TEST_ASSERT_EQUAL_INT64(1, g_node.cnt.rej_dlc);
    TEST_ASSERT_EQUAL_INT64(1, g_node.cnt.rej_crc);
    TEST_ASSERT_EQUAL_INT64(1, g_node.cnt.rej_unknown);
    TEST_ASSERT_EQUAL_INT64(1, g_node.cnt.rej_repeat);
    TEST_ASSERT_EQUAL_INT64(1, g_node.cnt.accepted_motor);
    TEST_ASSERT_EQUAL_INT64(4, hil_node_rejected(&g_node.cnt));
    TEST_ASSERT_EQUAL_INT64(5, g_node.cnt.rx_frames);
}

static void test_full_scale_voltage_is_accepted(void)
{
    /* the speed loop clamps at exactly 24 V: raw 24000 must decode to 24 V, not above it */
    setup_node(HIL_NODE_LOCKSTEP, 3);
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_OK, send_motor(0, 24.0, 1, 1));
    plant_actuators_t u;
    hil_node_end_tick(&g_node, 2, &u);
    TEST_ASSERT_TRUE(u.motor_voltage_V == 24.0);
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_OK, send_motor(1, -24.0, 1, 3));
    hil_node_end_tick(&g_node, 4, &u);
    TEST_ASSERT_TRUE(u.motor_voltage_V == -24.0);
    TEST_ASSERT_EQUAL_INT64(0, g_node.cnt.rej_range);
}

static void test_out_of_range_values_rejected_and_command_held(void)
{
    setup_node(HIL_NODE_LOCKSTEP, 3);
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_OK, send_motor(0, 6.0, 1, 1));
    plant_actuators_t u;
    hil_node_end_tick(&g_node, 2, &u);
    /* 30 V fits the int16 wire field (+/-32.767 V) but not the +/-24 V range. */
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_REJ_RANGE, send_motor(1, 30.0, 1, 3));
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_REJ_RANGE, send_motor(1, -32.768, 1, 4));
    uint8_t d[8];
    heater_frame(d, 1, 10001, 0); /* 100.01 % */
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_REJ_RANGE,
                            hil_node_on_frame(&g_node, RIGCAN_CTRL_HEATER_FRAME_ID, d, 8u, 5));
    heater_frame(d, 1, 0, 65535); /* 655.35 % */
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_REJ_RANGE,
                            hil_node_on_frame(&g_node, RIGCAN_CTRL_HEATER_FRAME_ID, d, 8u, 6));
    TEST_ASSERT_EQUAL_INT64(4, g_node.cnt.rej_range);
    TEST_ASSERT_FALSE(g_node.motor_this_tick);
    hil_node_end_tick(&g_node, 7, &u);
    TEST_ASSERT_FLOAT_WITHIN(1e-3, 6.0, u.motor_voltage_V); /* held */
    TEST_ASSERT_FLOAT_WITHIN(0.0, 0.0, u.heater_duty_a);
}

static void test_lockstep_past_and_future_ticks_rejected(void)
{
    setup_node(HIL_NODE_LOCKSTEP, 100);
    plant_actuators_t u;
    for (uint16_t t = 0; t < 5; t++) {
        TEST_ASSERT_EQUAL_INT64(HIL_NODE_OK, send_motor(t, 1.0, 1, t));
        hil_node_end_tick(&g_node, t, &u);
    }
    /* now at tick 5 */
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_REJ_PAST, send_motor(4, 2.0, 1, 10));
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_REJ_PAST, send_motor(0, 2.0, 1, 10));
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_REJ_FUTURE, send_motor(6, 2.0, 1, 10));
    TEST_ASSERT_EQUAL_INT64(2, g_node.cnt.rej_past);
    TEST_ASSERT_EQUAL_INT64(1, g_node.cnt.rej_future);
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_OK, send_motor(5, 2.0, 1, 10));
}

static void test_tick_wraps_at_16_bits(void)
{
    setup_node(HIL_NODE_LOCKSTEP, 100);
    g_node.tick = 65535u;
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_OK, send_motor(65535u, 1.0, 1, 1));
    plant_actuators_t u;
    hil_node_end_tick(&g_node, 2, &u);
    TEST_ASSERT_EQUAL_INT64(65536u, g_node.tick);
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_REJ_PAST, send_motor(65535u, 1.0, 1, 3));
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_OK, send_motor(0, 1.0, 1, 4));
}

static void test_realtime_replay_rejected_same_tick_accepted(void)
{
    setup_node(HIL_NODE_REALTIME, 20);
    plant_actuators_t u;
    for (int i = 0; i < 10; i++) {
        hil_node_end_tick(&g_node, (uint32_t)i, &u);
    }
    /* at tick 10; the controller answers tick 8 twice (it had no newer sensor frame) */
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_OK, send_motor(8, 3.0, 1, 20));
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_OK, send_motor(8, 3.5, 1, 21));
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_REJ_PAST, send_motor(7, 9.0, 1, 22)); /* older: replay */
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_REJ_FUTURE, send_motor(11, 9.0, 1, 23));
    hil_node_end_tick(&g_node, 24, &u);
    TEST_ASSERT_FLOAT_WITHIN(1e-3, 3.5, u.motor_voltage_V);
    for (int i = 0; i < 300; i++) {
        hil_node_end_tick(&g_node, 30, &u);
    }
    /* at tick 311: a command for tick 9 is too old (> HIL_NODE_REALTIME_AGE) */
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_REJ_PAST, send_motor(9, 1.0, 1, 40));
}

static void test_misses_hold_then_lost_then_safe_then_recover(void)
{
    setup_node(HIL_NODE_LOCKSTEP, 3);
    plant_actuators_t u;
    uint8_t d[8];
    heater_frame(d, 0, 5000, 4000);
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_OK,
                            hil_node_on_frame(&g_node, RIGCAN_CTRL_HEATER_FRAME_ID, d, 8u, 1));
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_OK, send_motor(0, 8.0, 1, 1));
    TEST_ASSERT_FALSE(hil_node_end_tick(&g_node, 2, &u));
    /* two misses: command held */
    TEST_ASSERT_TRUE(hil_node_end_tick(&g_node, 3, &u));
    TEST_ASSERT_FLOAT_WITHIN(1e-3, 8.0, u.motor_voltage_V);
    TEST_ASSERT_TRUE(hil_node_end_tick(&g_node, 4, &u));
    TEST_ASSERT_FLOAT_WITHIN(1e-9, 0.5, u.heater_duty_a);
    TEST_ASSERT_FALSE(g_node.lost);
    /* third miss: lost, safe state */
    TEST_ASSERT_TRUE(hil_node_end_tick(&g_node, 5, &u));
    TEST_ASSERT_TRUE(g_node.lost);
    TEST_ASSERT_FLOAT_WITHIN(0.0, 0.0, u.motor_voltage_V);
    TEST_ASSERT_FLOAT_WITHIN(0.0, 0.0, u.heater_duty_a);
    TEST_ASSERT_FLOAT_WITHIN(0.0, 0.0, u.heater_duty_b);
    TEST_ASSERT_EQUAL_INT64(3, g_node.cnt.misses);
    TEST_ASSERT_EQUAL_INT64(1, g_node.cnt.lost_events);
    /* a heartbeat alone does not bring it back */
    status_frame(d, 1);
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_OK,
                            hil_node_on_frame(&g_node, RIGCAN_CTRL_STATUS_FRAME_ID, d, 8u, 6));
    hil_node_end_tick(&g_node, 7, &u);
    TEST_ASSERT_TRUE(g_node.lost);
    /* a motor command does; the heaters stay off until the controller sends them again */
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_OK, send_motor((uint16_t)g_node.tick, 4.0, 1, 8));
    hil_node_end_tick(&g_node, 9, &u);
    TEST_ASSERT_FALSE(g_node.lost);
    TEST_ASSERT_FLOAT_WITHIN(1e-3, 4.0, u.motor_voltage_V);
    TEST_ASSERT_FLOAT_WITHIN(0.0, 0.0, u.heater_duty_a);
    TEST_ASSERT_EQUAL_INT64(1, g_node.cnt.lost_events);
}

static void test_lost_after_time_bound(void)
{
    hil_node_cfg_t cfg = {
        .mode = HIL_NODE_LOCKSTEP, .lost_after_misses = 100, .lost_after_us = 25000};
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_OK, hil_node_init(&g_node, &cfg));
    g_alive_motor = 0;
    plant_actuators_t u;
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_OK, send_motor(0, 5.0, 1, 1000));
    hil_node_end_tick(&g_node, 1100, &u);
    /* a miss 19 ms after the last command: held; one at 26 ms: lost, whatever the count */
    TEST_ASSERT_TRUE(hil_node_end_tick(&g_node, 20000, &u));
    TEST_ASSERT_FALSE(g_node.lost);
    TEST_ASSERT_FLOAT_WITHIN(1e-3, 5.0, u.motor_voltage_V);
    TEST_ASSERT_TRUE(hil_node_end_tick(&g_node, 26000, &u));
    TEST_ASSERT_TRUE(g_node.lost);
    TEST_ASSERT_FLOAT_WITHIN(0.0, 0.0, u.motor_voltage_V);
    TEST_ASSERT_EQUAL_INT64(2, g_node.cnt.misses);
    /* the bound works across the 32-bit wrap of now_us */
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_OK, hil_node_init(&g_node, &cfg));
    g_alive_motor = 0;
    TEST_ASSERT_EQUAL_INT64(HIL_NODE_OK, send_motor(0, 5.0, 1, 0xFFFFF000u));
    hil_node_end_tick(&g_node, 0xFFFFF100u, &u);
    TEST_ASSERT_TRUE(hil_node_end_tick(&g_node, 10000u, &u)); /* 14 ms later, wrapped */
    TEST_ASSERT_FALSE(g_node.lost);
    TEST_ASSERT_TRUE(hil_node_end_tick(&g_node, 30000u, &u));
    TEST_ASSERT_TRUE(g_node.lost);
}

static void test_no_misses_before_controller_heard(void)
{
    setup_node(HIL_NODE_REALTIME, 2);
    plant_actuators_t u;
    for (int i = 0; i < 50; i++) {
        TEST_ASSERT_FALSE(hil_node_end_tick(&g_node, (uint32_t)i, &u));
    }
    TEST_ASSERT_EQUAL_INT64(0, g_node.cnt.misses);
    TEST_ASSERT_FALSE(g_node.lost);
    TEST_ASSERT_FLOAT_WITHIN(0.0, 0.0, u.motor_voltage_V);
}

static void test_tx_frames_order_content_and_crc(void)
{
    setup_node(HIL_NODE_LOCKSTEP, 3);
    plant_sensors_t y;
    memset(&y, 0, sizeof y);
    y.encoder_count = 0x12345u;
    y.probe_x_m = 250.5e-6;
    y.probe_y_m = -5e-3; /* beyond the probe range: clamped */
    y.accel_x_m_s2 = 1.5;
    y.accel_y_m_s2 = -2.0;
    y.tc_a_degc = 30.25;
    y.tc_b_degc = NAN;
    hil_node_frame_t f[HIL_NODE_MAX_TX_FRAMES];
    size_t n = hil_node_tx_frames(&g_node, &y, false, f, HIL_NODE_MAX_TX_FRAMES);
    TEST_ASSERT_EQUAL_INT64(3, n); /* tick 0: THERMO, ACCEL, ENC_PROBE */
    TEST_ASSERT_EQUAL_INT64(RIGCAN_PLANT_THERMO_FRAME_ID, f[0].can_id);
    TEST_ASSERT_EQUAL_INT64(RIGCAN_PLANT_ACCEL_FRAME_ID, f[1].can_id);
    TEST_ASSERT_EQUAL_INT64(RIGCAN_PLANT_ENC_PROBE_FRAME_ID, f[2].can_id);
    for (size_t i = 0; i < n; i++) {
        TEST_ASSERT_EQUAL_INT64(rig_e2e_frame_crc(f[i].can_id, f[i].data), f[i].data[0]);
    }
    struct rigcan_plant_thermo_t t;
    TEST_ASSERT_EQUAL_INT64(0, rigcan_plant_thermo_unpack(&t, f[0].data, 8u));
    TEST_ASSERT_EQUAL_INT64(0, t.tc_fault_a);
    TEST_ASSERT_EQUAL_INT64(1, t.tc_fault_b);
    TEST_ASSERT_FLOAT_WITHIN(0.006f, 30.25f, rigcan_plant_thermo_temp_a_decode(t.temp_a));
    struct rigcan_plant_enc_probe_t e;
    TEST_ASSERT_EQUAL_INT64(0, rigcan_plant_enc_probe_unpack(&e, f[2].data, 8u));
    TEST_ASSERT_EQUAL_INT64(0x345u, e.encoder_count);
    TEST_ASSERT_EQUAL_INT64(0, e.tick);
    TEST_ASSERT_FLOAT_WITHIN(0.26f, 250.5f, rigcan_plant_enc_probe_probe_x_decode(e.probe_x));
    TEST_ASSERT_FLOAT_WITHIN(0.01f, -1024.0f, rigcan_plant_enc_probe_probe_y_decode(e.probe_y));
    struct rigcan_plant_accel_t a;
    TEST_ASSERT_EQUAL_INT64(0, rigcan_plant_accel_unpack(&a, f[1].data, 8u));
    TEST_ASSERT_FLOAT_WITHIN(0.003f, -2.0f, rigcan_plant_accel_accel_y_decode(a.accel_y));

    /* tick 5: PLANT_STATUS with the rx error counters, then ACCEL, ENC_PROBE */
    plant_actuators_t u;
    for (int i = 0; i < 5; i++) {
        hil_node_end_tick(&g_node, (uint32_t)i, &u);
    }
    uint8_t d[8] = {0};
    (void)hil_node_on_frame(&g_node, RIGCAN_CTRL_MOTOR_FRAME_ID, d, 3u, 9); /* wrong DLC */
    n = hil_node_tx_frames(&g_node, &y, true, f, HIL_NODE_MAX_TX_FRAMES);
    TEST_ASSERT_EQUAL_INT64(3, n);
    TEST_ASSERT_EQUAL_INT64(RIGCAN_PLANT_STATUS_FRAME_ID, f[0].can_id);
    struct rigcan_plant_status_t s;
    TEST_ASSERT_EQUAL_INT64(0, rigcan_plant_status_unpack(&s, f[0].data, 8u));
    TEST_ASSERT_EQUAL_INT64(1, s.contact);
    TEST_ASSERT_EQUAL_INT64(5, s.tick);
    TEST_ASSERT_EQUAL_INT64(1, s.rx_err_dlc);
    /* alive counters advance per ID */
    n = hil_node_tx_frames(&g_node, &y, true, f, HIL_NODE_MAX_TX_FRAMES);
    TEST_ASSERT_EQUAL_INT64(2, rig_e2e_alive(f[2].data));
}

/* a late or frozen plant clock (fault injection): the frames carry tick - clock_lag, the
 * schedule of the frames stays the node's own */
static void test_clock_lag_changes_the_wire_tick_only(void)
{
    setup_node(HIL_NODE_LOCKSTEP, 3);
    plant_actuators_t u;
    for (int i = 0; i < 23; i++) {
        hil_node_end_tick(&g_node, (uint32_t)i, &u);
    }
    plant_sensors_t y;
    memset(&y, 0, sizeof y);
    g_node.clock_lag = 20;
    hil_node_frame_t f[HIL_NODE_MAX_TX_FRAMES];
    const size_t n = hil_node_tx_frames(&g_node, &y, false, f, HIL_NODE_MAX_TX_FRAMES);
    TEST_ASSERT_EQUAL_INT64(2, n); /* tick 23: ACCEL, ENC_PROBE */
    struct rigcan_plant_enc_probe_t e;
    TEST_ASSERT_EQUAL_INT64(0, rigcan_plant_enc_probe_unpack(&e, f[1].data, 8u));
    TEST_ASSERT_EQUAL_INT64(3, e.tick);
    TEST_ASSERT_EQUAL_INT64(23, g_node.tick);
}

static void test_random_traffic_never_breaks_the_node(void)
{
    setup_node(HIL_NODE_REALTIME, 20);
    uint64_t x = 0x9E3779B97F4A7C15ull;
    const uint32_t ids[] = {RIGCAN_CTRL_MOTOR_FRAME_ID, RIGCAN_CTRL_HEATER_FRAME_ID,
                            RIGCAN_CTRL_STATUS_FRAME_ID, 0x123u};
    plant_actuators_t u;
    uint64_t accepted = 0;
    for (int i = 0; i < 200000; i++) {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        uint8_t d[8];
        memcpy(d, &x, 8);
        size_t dlc = (size_t)((x >> 60) & 0xFu) > 8u ? 8u : (size_t)((x >> 60) & 0xFu);
        int rc = hil_node_on_frame(&g_node, ids[(x >> 3) & 3u], d, dlc, (uint32_t)i);
        TEST_ASSERT_TRUE(rc == HIL_NODE_OK || rc == HIL_NODE_REJ_DLC ||
                         rc == HIL_NODE_REJ_UNKNOWN || rc == HIL_NODE_REJ_CRC ||
                         rc == HIL_NODE_REJ_REPEAT || rc == HIL_NODE_REJ_RANGE ||
                         rc == HIL_NODE_REJ_PAST || rc == HIL_NODE_REJ_FUTURE);
        accepted += rc == HIL_NODE_OK;
        if (i % 7 == 0) {
            hil_node_end_tick(&g_node, (uint32_t)i, &u);
            TEST_ASSERT_TRUE(isfinite(u.motor_voltage_V) && fabs(u.motor_voltage_V) <= 24.0);
            TEST_ASSERT_TRUE(u.heater_duty_a >= 0.0 && u.heater_duty_a <= 1.0);
            TEST_ASSERT_TRUE(u.heater_duty_b >= 0.0 && u.heater_duty_b <= 1.0);
        }
    }
    const hil_node_counters_t *c = &g_node.cnt;
    TEST_ASSERT_EQUAL_INT64(200000, c->rx_frames);
    TEST_ASSERT_EQUAL_INT64(c->accepted_motor + c->accepted_heater + c->accepted_status, accepted);
    TEST_ASSERT_EQUAL_INT64(c->rx_frames, hil_node_rejected(c) + accepted);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_init_rejects_bad_config);
    RUN_TEST(test_lockstep_accepts_command_for_current_tick);
    RUN_TEST(test_drive_disable_means_zero_volts);
    RUN_TEST(test_e2e_rejections_are_counted);
    RUN_TEST(test_full_scale_voltage_is_accepted);
    RUN_TEST(test_out_of_range_values_rejected_and_command_held);
    RUN_TEST(test_lockstep_past_and_future_ticks_rejected);
    RUN_TEST(test_tick_wraps_at_16_bits);
    RUN_TEST(test_realtime_replay_rejected_same_tick_accepted);
    RUN_TEST(test_misses_hold_then_lost_then_safe_then_recover);
    RUN_TEST(test_lost_after_time_bound);
    RUN_TEST(test_no_misses_before_controller_heard);
    RUN_TEST(test_tx_frames_order_content_and_crc);
    RUN_TEST(test_clock_lag_changes_the_wire_tick_only);
    RUN_TEST(test_random_traffic_never_breaks_the_node);
    return UNITY_END();
}
