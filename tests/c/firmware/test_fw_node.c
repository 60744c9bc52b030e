/* Unit tests of firmware/node/rig_node: frames in, steps, frames out; lockstep tick echo,
 * transmit schedule, every kind of bad frame counted and reaching the fault logic, e-stop
 * hold, command queue, safe shutdown frames. */
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "unity.h"

#include "node_fixture.h"

static void test_lockstep_boot_and_tick_echo(void)
{
    static fix_t f;
    fix_init(&f, true);
    for (int i = 0; i < 300; ++i) {
        plant_tick(&f);
    }
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, f.node.ctrl.sup.state);
    TEST_ASSERT_EQUAL_INT64(0, rig_e2e_error_total(&f.node.rx.cnt));
    /* the last step: tick 65299 % 65536 = 65299 -> motor (and nothing else at %10 == 9) */
    plant_tick(&f); /* tick 65300: heater before motor */
    TEST_ASSERT_TRUE(f.tx.n >= 2);
    TEST_ASSERT_EQUAL_INT64(RIG_ID_CTRL_HEATER, f.tx.id[0]);
    TEST_ASSERT_EQUAL_INT64(RIG_ID_CTRL_MOTOR, f.tx.id[1]);
    rig_motor_t m;
    TEST_ASSERT_EQUAL_INT64(0, rig_unpack_motor(f.tx.data[1], &m));
    TEST_ASSERT_EQUAL_INT64(65300, m.tick);
    TEST_ASSERT_FALSE(m.drive_enable);
    /* the plant side validates our frames */
    static const rig_e2e_rx_spec_t spec[] = {{RIG_ID_CTRL_MOTOR, 0}, {RIG_ID_CTRL_HEATER, 0}};
    rig_e2e_rx_t prx;
    TEST_ASSERT_EQUAL_INT64(0, rig_e2e_rx_init(&prx, spec, 2));
    TEST_ASSERT_TRUE(rig_e2e_rx_accept(&prx, f.tx.id[1], f.tx.data[1], 8, 0) >= 0);
    /* across the 16-bit tick wrap the extended tick keeps counting */
    for (int i = 0; i < 300; ++i) {
        plant_tick(&f);
    }
    TEST_ASSERT_EQUAL_INT64(65600u, f.node.tick_ext);
    TEST_ASSERT_EQUAL_INT64(0, f.node.tick_mismatch);
}

static void test_telemetry_schedule(void)
{
    static fix_t f;
    fix_init(&f, true);
    f.tick = 0u;
    int seen[0x400] = {0};
    for (int i = 0; i < 1000; ++i) {
        plant_tick(&f);
        for (int j = 0; j < f.tx.n; ++j) {
            ++seen[f.tx.id[j] & 0x3FF];
        }
    }
    TEST_ASSERT_EQUAL_INT64(1000, seen[RIG_ID_CTRL_MOTOR]);
    TEST_ASSERT_EQUAL_INT64(100, seen[RIG_ID_CTRL_HEATER]);
    TEST_ASSERT_EQUAL_INT64(50, seen[RIG_ID_CTRL_TELEM_SPEED]);
    TEST_ASSERT_EQUAL_INT64(50, seen[RIG_ID_CTRL_TELEM_CHAMBER]);
    TEST_ASSERT_EQUAL_INT64(50, seen[RIG_ID_CTRL_TELEM_VIB]);
    TEST_ASSERT_EQUAL_INT64(10, seen[RIG_ID_CTRL_STATUS]);
    TEST_ASSERT_EQUAL_INT64(10, seen[RIG_ID_CTRL_TELEM_TIMING]);
    TEST_ASSERT_EQUAL_INT64(10, seen[RIG_ID_CTRL_TELEM_RXERR]);
}

static void test_bad_frames_counted_and_fault(void)
{
    static fix_t f;
    fix_init(&f, true);
    for (int i = 0; i < 200; ++i) {
        plant_tick(&f);
    }
    uint8_t b[8];
    const rig_accel_t ac = {.tick = f.tick};
    rig_pack_accel(&ac, &f.al_acc, b);
    TEST_ASSERT_EQUAL_INT64(0, rig_node_rx(&f.node, RIG_ID_PLANT_ACCEL, b, 8, 0));
    TEST_ASSERT_EQUAL_INT64(RIG_E2E_ERR_REPEAT, rig_node_rx(&f.node, RIG_ID_PLANT_ACCEL, b, 8, 0));
    TEST_ASSERT_EQUAL_INT64(RIG_E2E_ERR_DLC, rig_node_rx(&f.node, RIG_ID_PLANT_ACCEL, b, 6, 0));
    TEST_ASSERT_EQUAL_INT64(RIG_E2E_ERR_UNKNOWN, rig_node_rx(&f.node, 0x115, b, 8, 0));
    b[3] ^= 1u;
    TEST_ASSERT_EQUAL_INT64(RIG_E2E_ERR_CRC, rig_node_rx(&f.node, RIG_ID_PLANT_ACCEL, b, 8, 0));
    /* passes E2E but out of DBC range: a set-point of 100 degC */
    rig_setpoint_t sp = {.tref_a_degc = 50.0f, .tref_b_degc = 50.0f};
    uint8_t al = 0;
    rig_pack_setpoint(&sp, &al, b);
    b[2] = 0x10;
    b[3] = 0x27;
    b[0] = rig_e2e_frame_crc(RIG_ID_HOST_SETPOINT, b);
    TEST_ASSERT_EQUAL_INT64(RIG_NODE_ERR_DECODE,
                            rig_node_rx(&f.node, RIG_ID_HOST_SETPOINT, b, 8, 0));
    const rig_e2e_counters_t *c = &f.node.rx.cnt;
    TEST_ASSERT_EQUAL_INT64(1, c->repeated);
    TEST_ASSERT_EQUAL_INT64(1, c->wrong_dlc);
    TEST_ASSERT_EQUAL_INT64(1, c->unknown_id);
    TEST_ASSERT_EQUAL_INT64(1, c->bad_crc);
    TEST_ASSERT_EQUAL_INT64(1, f.node.decode_errors);
    plant_tick(&f);
    TEST_ASSERT_EQUAL_INT64(5, f.node.in.rx_errors);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, f.node.ctrl.sup.state); /* below the threshold */
    /* a storm of bad CRCs trips CTRL_F_CAN_ERRORS */
    for (int i = 0; i < 30; ++i) {
        (void)rig_node_rx(&f.node, RIG_ID_PLANT_ACCEL, b, 8, 0);
    }
    plant_tick(&f);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, f.node.ctrl.sup.state);
    TEST_ASSERT_TRUE((f.node.ctrl.sup.faults & CTRL_F_CAN_ERRORS) != 0u);
}

static void test_stale_sensors_realtime(void)
{
    static fix_t f;
    fix_init(&f, false);
    for (int i = 0; i < 200; ++i) {
        plant_tick(&f);
    }
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, f.node.ctrl.sup.state);
    /* the plant goes silent; the board keeps stepping on its own clock */
    uint32_t now = rig_node_tick_time_us(&f.node);
    for (int i = 0; i < 6; ++i) {
        now += 1000u;
        rig_node_step(&f.node, now, 0.001f);
    }
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, f.node.ctrl.sup.state);
    TEST_ASSERT_TRUE((f.node.ctrl.sup.faults & CTRL_F_SENSOR_STALE) != 0u);
    TEST_ASSERT_EQUAL_INT64(2, f.node.rx.cnt.stale); /* enc + accel */
    for (int i = 0; i < 100; ++i) {
        now += 1000u;
        rig_node_step(&f.node, now, 0.001f);
    }
    TEST_ASSERT_TRUE((f.node.ctrl.sup.faults & CTRL_F_PLANT_HB_LOST) != 0u);
}

static void test_custom_timeouts(void)
{
    static fix_t f;
    fix_init(&f, false);
    TEST_ASSERT_EQUAL_INT64(-RIG_EINVAL,
                            rig_node_set_timeouts(&f.node, 1000u, 0u, 0u)); /* < 2 ms */
    TEST_ASSERT_EQUAL_INT64(0, rig_node_set_timeouts(&f.node, 20000u, 200000u, 400000u));
    for (int i = 0; i < 200; ++i) {
        plant_tick(&f);
    }
    uint32_t now = rig_node_tick_time_us(&f.node);
    for (int i = 0; i < 19; ++i) {
        now += 1000u;
        rig_node_step(&f.node, now, 0.001f);
    }
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, f.node.ctrl.sup.state); /* 19 ms < 20 ms */
    now += 2000u;
    rig_node_step(&f.node, now, 0.001f);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, f.node.ctrl.sup.state);
    TEST_ASSERT_EQUAL_INT64(CTRL_F_SENSOR_STALE, f.node.ctrl.sup.faults);
}

static void test_estop_hold_and_command_queue(void)
{
    static fix_t f;
    fix_init(&f, true);
    for (int i = 0; i < 200; ++i) {
        plant_tick(&f);
    }
    uint8_t b[8];
    /* 5 commands before one step: 4 queued, 1 dropped, applied one per step (a STOP would
     * not queue: test_fw_cmdpath.c) */
    const uint8_t reqs[5] = {CTRL_REQ_SET_SPEED, CTRL_REQ_RUN, CTRL_REQ_HOLD, CTRL_REQ_RUN,
                             CTRL_REQ_SET_SPEED};
    for (int i = 0; i < 5; ++i) {
        const rig_host_cmd_t c = {
            .request = reqs[i], .target_speed_hz = 3.0f, .ramp_rate_hz_s = 1.0f};
        rig_pack_host_cmd(&c, &f.al_cmd, b);
        TEST_ASSERT_EQUAL_INT64(0, rig_node_rx(&f.node, RIG_ID_HOST_CMD, b, 8, 0));
    }
    TEST_ASSERT_EQUAL_INT64(1, f.node.cmd_dropped);
    plant_tick(&f);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, f.node.ctrl.sup.state);
    plant_tick(&f);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_RUN, f.node.ctrl.sup.state);
    plant_tick(&f);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_HOLD, f.node.ctrl.sup.state);
    plant_tick(&f);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_RUN, f.node.ctrl.sup.state);
    rig_motor_t m;
    TEST_ASSERT_EQUAL_INT64(
        0, rig_unpack_motor(f.tx.data[f.tx.id[0] == RIG_ID_CTRL_MOTOR ? 0 : 1], &m));
    TEST_ASSERT_TRUE(m.drive_enable);

    /* e-stop: one frame asserts it for 300 ms */
    const rig_estop_t es = {.estop = true};
    rig_pack_estop(&es, &f.al_es, b);
    TEST_ASSERT_EQUAL_INT64(
        0, rig_node_rx(&f.node, RIG_ID_HOST_ESTOP, b, 8, rig_node_tick_time_us(&f.node)));
    plant_tick(&f);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, f.node.ctrl.sup.state);
    for (int i = 0; i < 250; ++i) {
        plant_tick(&f);
    }
    TEST_ASSERT_TRUE(f.node.in.estop);
    for (int i = 0; i < 60; ++i) {
        plant_tick(&f);
    }
    TEST_ASSERT_FALSE(f.node.in.estop);
}

static void test_transmit_cadence_across_tick_wrap(void)
{
    static fix_t f;
    fix_init(&f, true); /* starts at tick 65000: the wire tick wraps after 536 ticks */
    long last_heater = -1, last_status = -1, last_sched = -1;
    int n_heater = 0, n_status = 0;
    for (long k = 0; k < 1500; ++k) {
        plant_tick(&f);
        for (int j = 0; j < f.tx.n; ++j) {
            if (f.tx.id[j] == RIG_ID_CTRL_HEATER) {
                if (last_heater >= 0) {
                    TEST_ASSERT_EQUAL_INT64(10, k - last_heater); /* no beat lost at the wrap */
                }
                last_heater = k;
                ++n_heater;
            } else if (f.tx.id[j] == RIG_ID_CTRL_STATUS) {
                if (last_status >= 0) {
                    TEST_ASSERT_EQUAL_INT64(100, k - last_status);
                }
                last_status = k;
                ++n_status;
            } else if (f.tx.id[j] == RIG_ID_CTRL_TELEM_SCHED) {
                if (last_sched >= 0) {
                    TEST_ASSERT_EQUAL_INT64(100, k - last_sched);
                }
                last_sched = k;
            }
        }
    }
    TEST_ASSERT_EQUAL_INT64(150, n_heater);
    TEST_ASSERT_EQUAL_INT64(15, n_status);
    /* the phase is the extended tick's: heater on ticks whose 32-bit value is a multiple of 10 */
    TEST_ASSERT_EQUAL_INT64(f.node.tick_phase, f.node.tick_ext % 100u);
}

static void send_entry(fix_t *f, uint8_t table, uint8_t i, uint8_t n, float hz, float degc)
{
    uint8_t b[8];
    const rig_sched_entry_t e = {
        .table = table, .index = i, .count = n, .speed_hz = hz, .setpoint_degc = degc};
    rig_pack_sched_entry(&e, &f->al_se, b);
    TEST_ASSERT_EQUAL_INT64(0, rig_node_rx(&f->node, RIG_ID_HOST_SCHED_ENTRY, b, 8, 0));
}

static void send_op(fix_t *f, uint8_t op, uint8_t table, uint8_t n, uint16_t csum)
{
    uint8_t b[8];
    const rig_sched_commit_t c = {
        .op = op, .table = table, .count = n, .checksum = csum, .follow_a = true, .follow_b = true};
    rig_pack_sched_commit(&c, &f->al_sc, b);
    TEST_ASSERT_EQUAL_INT64(0, rig_node_rx(&f->node, RIG_ID_HOST_SCHED_COMMIT, b, 8, 0));
}

static bool last_sched_telem(fix_t *f, rig_telem_sched_t *m)
{
    for (int i = 0; i < 100; ++i) {
        plant_tick(f);
        for (int j = 0; j < f->tx.n; ++j) {
            if (f->tx.id[j] == RIG_ID_CTRL_TELEM_SCHED) {
                return rig_unpack_telem_sched(f->tx.data[j], m) == 0;
            }
        }
    }
    return false;
}

static void test_schedule_over_frames(void)
{
    static fix_t f;
    fix_init(&f, true);
    for (int i = 0; i < 200; ++i) {
        plant_tick(&f);
    }
    const uint16_t mhz[3] = {0u, 4000u, 12300u}, cdeg[3] = {3000u, 7000u, 5000u};
    for (uint8_t i = 0; i < 3; ++i) {
        send_entry(&f, 0, i, 3, 0.001f * (float)mhz[i], 0.01f * (float)cdeg[i]);
    }
    send_op(&f, TSCHED_OP_COMMIT, 0, 3, tsched_checksum(0, 3, mhz, cdeg));
    send_op(&f, TSCHED_OP_ON, 0, 0, 0);
    rig_telem_sched_t m;
    TEST_ASSERT_TRUE(last_sched_telem(&f, &m));
    TEST_ASSERT_TRUE(m.on && m.ramp_valid && m.follow_a && m.follow_b);
    TEST_ASSERT_FALSE(m.steady_valid || m.rejected);
    TEST_ASSERT_FLOAT_WITHIN(1e-3f, 30.0f, m.setpoint_degc);
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 30.0f,
                             f.node.ctrl.ch[0].target_degc); /* standing: 0 Hz entry */
    TEST_ASSERT_TRUE(f.node.ctrl.ch[1].enabled);

    /* a steady table with a bad checksum: rejected, counted, status bit; ramp table kept */
    send_entry(&f, 1, 0, 2, 0.0f, 40.0f);
    send_entry(&f, 1, 1, 2, 9.0f, 60.0f);
    send_op(&f, TSCHED_OP_COMMIT, 1, 2, 0x1234u);
    TEST_ASSERT_TRUE(last_sched_telem(&f, &m));
    TEST_ASSERT_TRUE(m.rejected && m.ramp_valid && m.on);
    TEST_ASSERT_FALSE(m.steady_valid);
    TEST_ASSERT_EQUAL_INT64(1, m.reject_count);
    TEST_ASSERT_EQUAL_INT64(TSCHED_E_CHECKSUM, m.last_error);

    /* an entry that passes E2E but is out of its DBC range (Count 0): a decode error, and
     * the schedule counts a refused entry (its transfer is closed) */
    uint8_t b[8];
    const rig_sched_entry_t e = {.table = 1, .index = 0, .count = 2, .setpoint_degc = 40.0f};
    rig_pack_sched_entry(&e, &f.al_se, b);
    b[2] = (uint8_t)(b[2] & 0x0Fu); /* Count bits 20..24 -> 0 */
    b[3] = (uint8_t)(b[3] & 0xFEu);
    b[0] = rig_e2e_frame_crc(RIG_ID_HOST_SCHED_ENTRY, b);
    TEST_ASSERT_EQUAL_INT64(RIG_NODE_ERR_DECODE,
                            rig_node_rx(&f.node, RIG_ID_HOST_SCHED_ENTRY, b, 8, 0));
    TEST_ASSERT_EQUAL_INT64(1, f.node.decode_errors);
    TEST_ASSERT_EQUAL_INT64(1, f.node.ctrl.sched.entry_errors);
    TEST_ASSERT_EQUAL_INT64(TSCHED_E_DECODE, f.node.ctrl.sched.last_error);
    /* a corrupted frame never reaches the schedule: rejected by its CRC */
    send_entry(&f, 1, 0, 2, 0.0f, 40.0f);
    rig_pack_sched_entry(&e, &f.al_se, b);
    b[6] ^= 0x01u;
    TEST_ASSERT_EQUAL_INT64(RIG_E2E_ERR_CRC,
                            rig_node_rx(&f.node, RIG_ID_HOST_SCHED_ENTRY, b, 8, 0));
    TEST_ASSERT_TRUE(f.node.ctrl.sched.st_open);
    TEST_ASSERT_EQUAL_INT64(1, f.node.ctrl.sched.st_next);

    /* a host set-point frame turns the schedule off */
    const rig_setpoint_t sp = {
        .enable_a = true, .enable_b = true, .tref_a_degc = 40.0f, .tref_b_degc = 40.0f};
    rig_pack_setpoint(&sp, &f.al_cmd, b);
    TEST_ASSERT_EQUAL_INT64(0, rig_node_rx(&f.node, RIG_ID_HOST_SETPOINT, b, 8, 0));
    TEST_ASSERT_TRUE(last_sched_telem(&f, &m));
    TEST_ASSERT_FALSE(m.on);
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 40.0f, f.node.ctrl.ch[0].target_degc);
}

static void test_send_safe_and_tx_failures(void)
{
    static fix_t f;
    fix_init(&f, true);
    for (int i = 0; i < 10; ++i) {
        plant_tick(&f);
    }
    f.tx.n = 0;
    rig_node_send_safe(&f.node);
    TEST_ASSERT_EQUAL_INT64(2, f.tx.n);
    rig_heater_t h;
    rig_motor_t m;
    TEST_ASSERT_EQUAL_INT64(0, rig_unpack_heater(f.tx.data[0], &h));
    TEST_ASSERT_EQUAL_INT64(0, rig_unpack_motor(f.tx.data[1], &m));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, h.duty_a);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, m.motor_voltage_V);
    TEST_ASSERT_FALSE(m.drive_enable);
    f.tx.fail = 1;
    rig_node_send_safe(&f.node);
    TEST_ASSERT_EQUAL_INT64(2, f.node.tx_fail);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_lockstep_boot_and_tick_echo);
    RUN_TEST(test_telemetry_schedule);
    RUN_TEST(test_bad_frames_counted_and_fault);
    RUN_TEST(test_stale_sensors_realtime);
    RUN_TEST(test_custom_timeouts);
    RUN_TEST(test_estop_hold_and_command_queue);
    RUN_TEST(test_send_safe_and_tx_failures);
    RUN_TEST(test_transmit_cadence_across_tick_wrap);
    RUN_TEST(test_schedule_over_frames);
    return UNITY_END();
}
