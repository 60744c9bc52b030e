/* Regression tests of the host command path (issue 11 part 4): forged frames with a correct
 * CRC and alive counter, driven through rig_node_rx / rig_node_step. A stop and an e-stop win
 * whatever the counters and the queue hold; a restarted host is resynchronised by its new
 * session, a replayed frame is not taken, two live sessions are a fault (HOST_SESSION) that
 * ends the resynchronisations; a command flood raises CMD_RATE; the e-stop cannot
 * be masked; a lost host ramps the rotor to a stop; full scale survives the codec. */
#include <math.h>
#include <stdint.h>
#include <stdio.h>

#include "unity.h"

#include "node_fixture.h"
#include "rig_bounds.h"

/* A host command frame with the given alive counter (CRC correct). */
static void cmd_frame(uint8_t req, float hz, float rate, uint8_t alive, uint8_t b[8])
{
    const rig_host_cmd_t c = {.request = req, .target_speed_hz = hz, .ramp_rate_hz_s = rate};
    rig_pack_host_cmd(&c, &alive, b);
}

static int send_cmd(fix_t *f, uint8_t req, float hz, float rate)
{
    uint8_t b[8];
    cmd_frame(req, hz, rate, f->al_cmd, b);
    f->al_cmd = (uint8_t)((f->al_cmd + 1u) & 0x0Fu);
    return rig_node_rx(&f->node, RIG_ID_HOST_CMD, b, 8, rig_node_tick_time_us(&f->node));
}

static int send_estop(fix_t *f, bool on, uint8_t alive)
{
    uint8_t b[8];
    const rig_estop_t e = {.estop = on};
    rig_pack_estop(&e, &alive, b);
    return rig_node_rx(&f->node, RIG_ID_HOST_ESTOP, b, 8, rig_node_tick_time_us(&f->node));
}

static void heartbeat(fix_t *f, uint32_t session)
{
    uint8_t b[8];
    const rig_host_heartbeat_t hb = {.session = session};
    rig_pack_host_heartbeat(&hb, &f->al_hb, b);
    TEST_ASSERT_EQUAL_INT64(
        0, rig_node_rx(&f->node, RIG_ID_HOST_HEARTBEAT, b, 8, rig_node_tick_time_us(&f->node)));
}

/* Ticks with the encoder following the speed reference (2000 counts/rev = 2 counts/ms/Hz). */
static void run_ticks(fix_t *f, int n)
{
    for (int i = 0; i < n; ++i) {
        const float ref = f->node.ctrl.ramp.out;
        f->enc_step = (uint32_t)lroundf(2.0f * (ref > 0.0f ? ref : 0.0f));
        plant_tick(f);
    }
}

static uint8_t state(const fix_t *f)
{
    return f->node.ctrl.sup.state;
}

static void boot(fix_t *f, const ctrl_calib_t *cal)
{
    fix_init_cal(f, cal, true);
    f->enc_step = 0u;
    run_ticks(f, 300);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, state(f));
}

/* ---- codec resolution ---- */

static void test_full_scale_survives_the_codec(void)
{
    uint8_t alive = 0u;
    uint8_t b[8];
    for (int sign = -1; sign <= 1; sign += 2) {
        const rig_motor_t m = {.drive_enable = true, .motor_voltage_V = (float)sign * 24.0f};
        rig_pack_motor(&m, &alive, b);
        rig_motor_t d;
        TEST_ASSERT_EQUAL_INT64(0, rig_unpack_motor(b, &d));
        TEST_ASSERT_TRUE(d.motor_voltage_V == (float)sign * RIG_CTRL_MOTOR_MOTOR_VOLTAGE_MAX);
        TEST_ASSERT_TRUE(fabsf(d.motor_voltage_V) <= 24.0f); /* the plant node's check */
    }
    const rig_host_cmd_t c = {
        .request = CTRL_REQ_RUN, .target_speed_hz = 24.0f, .ramp_rate_hz_s = 10.0f};
    rig_pack_host_cmd(&c, &alive, b);
    rig_host_cmd_t cd;
    TEST_ASSERT_EQUAL_INT64(0, rig_unpack_host_cmd(b, &cd));
    TEST_ASSERT_TRUE(cd.target_speed_hz == 24.0f && cd.ramp_rate_hz_s == 10.0f);
    const rig_setpoint_t s = {.tref_a_degc = 85.0f, .tref_b_degc = 20.0f};
    rig_pack_setpoint(&s, &alive, b);
    rig_setpoint_t sd;
    TEST_ASSERT_EQUAL_INT64(0, rig_unpack_setpoint(b, &sd));
    TEST_ASSERT_TRUE(sd.tref_a_degc == 85.0f && sd.tref_b_degc == 20.0f);
    /* every raw value of a 16-bit scaled signal decodes within its bounds */
    for (int32_t raw = 0; raw <= 65535; ++raw) {
        const float v = rig_plant_thermo_temp_a_decode((uint16_t)raw);
        TEST_ASSERT_TRUE(v >= RIG_PLANT_THERMO_TEMP_A_MIN && v <= RIG_PLANT_THERMO_TEMP_A_MAX);
    }
}

static void test_run_at_the_highest_target_is_taken(void)
{
    static fix_t f;
    boot(&f, NULL);
    TEST_ASSERT_EQUAL_INT64(0, send_cmd(&f, CTRL_REQ_RUN, RIG_HOST_CMD_TARGET_SPEED_MAX, 10.0f));
    run_ticks(&f, 1);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_RUN, state(&f));
    TEST_ASSERT_TRUE(f.node.ctrl.target_hz == 24.0f);
    TEST_ASSERT_EQUAL_INT64(0, f.node.ctrl.cmd_rejected);
}

/* ---- stop and e-stop win ---- */

static void test_first_stop_after_a_bridge_restart_is_taken(void)
{
    /* Whatever counter the old bridge used last, the restarted one's first STOP (counter 0,
     * no heartbeat from it yet) stops the rotor in the next step. */
    for (uint8_t last = 0; last < 16u; ++last) {
        static fix_t f;
        boot(&f, NULL);
        f.al_cmd = last;
        TEST_ASSERT_EQUAL_INT64(0, send_cmd(&f, CTRL_REQ_RUN, 5.0f, 5.0f));
        run_ticks(&f, 200);
        TEST_ASSERT_EQUAL_INT64(CTRL_STATE_RUN, state(&f));
        f.al_cmd = 0u; /* the bridge restarts */
        TEST_ASSERT_EQUAL_INT64(0, send_cmd(&f, CTRL_REQ_STOP, 0.0f, 0.0f));
        run_ticks(&f, 1);
        TEST_ASSERT_EQUAL_INT64(CTRL_STATE_STOP, state(&f));
    }
}

static void test_forged_estop_release_cannot_hide_real_estops(void)
{
    static fix_t f;
    boot(&f, NULL);
    TEST_ASSERT_EQUAL_INT64(0, send_estop(&f, false, 3u)); /* the host's last frame */
    TEST_ASSERT_EQUAL_INT64(0, send_estop(&f, false, 4u)); /* forged: takes counter 4 */
    for (uint8_t k = 0; k < 5u; ++k) {                     /* the real e-stop: 4, 5, ... */
        TEST_ASSERT_EQUAL_INT64(0, send_estop(&f, true, (uint8_t)(4u + k)));
    }
    run_ticks(&f, 1);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, state(&f));
    TEST_ASSERT_TRUE((f.node.ctrl.sup.faults & CTRL_F_ESTOP) != 0u);
    /* a repeated or any-counter e-stop is taken too */
    TEST_ASSERT_EQUAL_INT64(0, send_estop(&f, true, 8u));
    TEST_ASSERT_EQUAL_INT64(0, send_estop(&f, true, 8u));
}

static void test_fault_mask_zero_cannot_mask_the_estop(void)
{
    static fix_t f;
    ctrl_calib_t cal;
    ctrl_calib_default(&cal);
    cal.fault_mask = 0u;
    boot(&f, &cal);
    TEST_ASSERT_EQUAL_INT64(0, send_cmd(&f, CTRL_REQ_RUN, 5.0f, 5.0f));
    run_ticks(&f, 100);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_RUN, state(&f));
    TEST_ASSERT_EQUAL_INT64(0, send_estop(&f, true, 0u));
    run_ticks(&f, 1);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, state(&f));
    TEST_ASSERT_EQUAL_INT64(CTRL_F_ESTOP, f.node.ctrl.sup.faults);
    TEST_ASSERT_FALSE(f.node.out.drive_enable);
}

static void test_replayed_run_after_a_stop_is_refused(void)
{
    static fix_t f;
    boot(&f, NULL);
    uint8_t run[8];
    cmd_frame(CTRL_REQ_RUN, 20.0f, 5.0f, f.al_cmd, run); /* recorded by the attacker */
    TEST_ASSERT_EQUAL_INT64(0, send_cmd(&f, CTRL_REQ_RUN, 20.0f, 5.0f));
    run_ticks(&f, 500);
    TEST_ASSERT_EQUAL_INT64(0, send_cmd(&f, CTRL_REQ_STOP, 0.0f, 0.0f));
    run_ticks(&f, 3000);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, state(&f));
    const uint32_t now = rig_node_tick_time_us(&f.node);
    TEST_ASSERT_EQUAL_INT64(RIG_E2E_ERR_SEQ, rig_node_rx(&f.node, RIG_ID_HOST_CMD, run, 8, now));
    run_ticks(&f, 100);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, state(&f));
    TEST_ASSERT_TRUE(f.node.out.motor_voltage_V == 0.0f);
    TEST_ASSERT_EQUAL_INT64(1, f.node.rx.cnt.out_of_seq);
}

static void test_flood_cannot_drop_a_stop_and_raises_cmd_rate(void)
{
    /* 5 valid SET_SPEED per ms with a STOP every 10 ms: every STOP is taken. With CMD_RATE a
     * warning the first STOP stops the rotor in the next step; by default CMD_RATE faults. */
    for (int masked = 1; masked >= 0; --masked) {
        static fix_t f;
        ctrl_calib_t cal;
        ctrl_calib_default(&cal);
        if (masked) {
            cal.fault_mask = CTRL_F_ALL & ~CTRL_F_CMD_RATE;
        }
        boot(&f, &cal);
        TEST_ASSERT_EQUAL_INT64(0, send_cmd(&f, CTRL_REQ_RUN, 10.0f, 5.0f));
        run_ticks(&f, 500);
        int stops_taken = 0;
        int stop_step = -1;
        for (int ms = 0; ms < 200; ++ms) {
            for (int j = 0; j < 5; ++j) {
                (void)send_cmd(&f, CTRL_REQ_SET_SPEED, 12.0f, 5.0f);
            }
            if (ms % 10 == 5) {
                stops_taken += send_cmd(&f, CTRL_REQ_STOP, 0.0f, 0.0f) == 0;
            }
            run_ticks(&f, 1);
            if (stop_step < 0 && state(&f) != CTRL_STATE_RUN) {
                stop_step = ms;
            }
        }
        TEST_ASSERT_EQUAL_INT64(20, stops_taken);
        TEST_ASSERT_TRUE(f.node.cmd_rate_dropped > 0u);
        if (masked) {
            TEST_ASSERT_EQUAL_INT64(5, stop_step); /* the step right after the first STOP */
            TEST_ASSERT_EQUAL_INT64(CTRL_STATE_STOP, state(&f));
            TEST_ASSERT_TRUE((f.node.ctrl.sup.warnings & CTRL_F_CMD_RATE) != 0u);
        } else {
            TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, state(&f));
            TEST_ASSERT_TRUE((f.node.ctrl.sup.faults & CTRL_F_CMD_RATE) != 0u);
            TEST_ASSERT_TRUE(stop_step >= 0 && stop_step <= 5);
            /* refused while the flood goes on, taken once it ended */
            for (int j = 0; j < 5; ++j) {
                (void)send_cmd(&f, CTRL_REQ_SET_SPEED, 12.0f, 5.0f);
            }
            (void)send_cmd(&f, CTRL_REQ_CLEAR_FAULTS, 0.0f, 0.0f);
            run_ticks(&f, 1);
            TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, state(&f));
            run_ticks(&f, 500);
            TEST_ASSERT_EQUAL_INT64(0, send_cmd(&f, CTRL_REQ_CLEAR_FAULTS, 0.0f, 0.0f));
            run_ticks(&f, 1);
            TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, state(&f));
        }
    }
}

/* ---- sessions and resynchronisation ---- */

static void test_new_session_resyncs_without_accepting_replays(void)
{
    static fix_t f;
    boot(&f, NULL); /* the fixture's host: session 0x5EE5, heartbeat every 100 ms */
    f.al_cmd = 0u;
    TEST_ASSERT_EQUAL_INT64(0, send_cmd(&f, CTRL_REQ_HOLD, 0.0f, 0.0f)); /* counter 0 */
    /* the same session: a repeat or a jump is refused */
    f.al_cmd = 0u;
    TEST_ASSERT_EQUAL_INT64(RIG_E2E_ERR_REPEAT, send_cmd(&f, CTRL_REQ_RUN, 5.0f, 5.0f));
    f.al_cmd = 9u;
    TEST_ASSERT_EQUAL_INT64(RIG_E2E_ERR_SEQ, send_cmd(&f, CTRL_REQ_RUN, 5.0f, 5.0f));
    run_ticks(&f, 1);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, state(&f));
    /* a restarted host (new session, counters from 0): its first RUN is taken */
    heartbeat(&f, 0xB0B0u);
    f.al_cmd = 9u; /* ... even when it repeats the counter taken over above */
    TEST_ASSERT_EQUAL_INT64(0, send_cmd(&f, CTRL_REQ_RUN, 5.0f, 5.0f));
    run_ticks(&f, 1);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_RUN, state(&f));
    TEST_ASSERT_EQUAL_INT64(2, f.node.session_changes); /* 0x5EE5 at boot, then 0xB0B0 */
}

/* The fixture's host sends its heartbeat at tick % 100 == 50: run to just after the next. */
static void run_past_host_heartbeat(fix_t *f)
{
    do {
        run_ticks(f, 1);
    } while ((f->tick + 99u) % 100u != 50u);
}

static void test_two_live_sessions_are_a_fault_and_stop_the_resyncs(void)
{
    static fix_t f;
    boot(&f, NULL);
    TEST_ASSERT_EQUAL_INT64(0, send_cmd(&f, CTRL_REQ_RUN, 5.0f, 5.0f));
    run_ticks(&f, 1000);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_RUN, state(&f));
    /* a second host (its own session) between the fixture host's heartbeats: the first
     * change cannot be told from a restart faster than the timeout, and is followed */
    run_past_host_heartbeat(&f);
    run_ticks(&f, 20);
    heartbeat(&f, 0xF0F0u);
    run_ticks(&f, 1);
    TEST_ASSERT_EQUAL_HEX32(0u, f.node.ctrl.sup.faults);
    TEST_ASSERT_EQUAL_UINT32(0xF0F0u, f.node.host_session);
    /* the forger's capture: the first host's last RUN, its counter already taken */
    uint8_t replay[8];
    cmd_frame(CTRL_REQ_RUN, 5.0f, 5.0f, (uint8_t)((f.al_cmd + 15u) & 0x0Fu), replay);
    /* the first host's next heartbeat: two sessions live -> HOST_SESSION, FAULT */
    int detect_ms = 0;
    while ((f.node.ctrl.sup.faults & CTRL_F_HOST_SESSION) == 0u && detect_ms < 200) {
        run_ticks(&f, 1);
        ++detect_ms;
    }
    TEST_ASSERT_TRUE(detect_ms <= 81); /* the fixture's heartbeat 80 ms later, one step */
    printf("host session conflict: detected %d ms after the second session\n", detect_ms + 1);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, state(&f));
    TEST_ASSERT_FALSE(f.node.out.drive_enable);
    TEST_ASSERT_EQUAL_UINT32(1u, f.node.session_conflicts);
    /* both keep sending: no more resyncs, a replayed frame is refused at every flip */
    const uint32_t changes = f.node.session_changes;
    for (int k = 0; k < 5; ++k) {
        run_past_host_heartbeat(&f);
        run_ticks(&f, 20);
        heartbeat(&f, 0xF0F0u);
        TEST_ASSERT_TRUE(
            rig_node_rx(&f.node, RIG_ID_HOST_CMD, replay, 8, rig_node_tick_time_us(&f.node)) < 0);
    }
    TEST_ASSERT_EQUAL_UINT32(changes, f.node.session_changes);
    TEST_ASSERT_EQUAL_UINT32(6u, f.node.session_conflicts);
    /* the clear is refused while both are live ... */
    TEST_ASSERT_EQUAL_INT64(0, send_cmd(&f, CTRL_REQ_CLEAR_FAULTS, 0.0f, 0.0f));
    run_ticks(&f, 1);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, state(&f));
    TEST_ASSERT_EQUAL_INT64(1, f.node.ctrl.sup.clear_refused);
    /* ... and taken once the second host has been silent for the host timeout (the first
     * host's heartbeat then restarts its session) and no conflicting heartbeat came for
     * another host timeout */
    run_ticks(&f, 300);
    TEST_ASSERT_TRUE(f.node.session_conflict);
    run_ticks(&f, 400);
    TEST_ASSERT_FALSE(f.node.session_conflict);
    TEST_ASSERT_EQUAL_UINT32(0x5EE5u, f.node.host_session);
    TEST_ASSERT_EQUAL_INT64(0, send_cmd(&f, CTRL_REQ_CLEAR_FAULTS, 0.0f, 0.0f));
    run_ticks(&f, 1);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, state(&f));
    TEST_ASSERT_EQUAL_HEX32(0u, f.node.ctrl.sup.faults);
}

static void test_a_host_restart_is_no_session_conflict(void)
{
    static fix_t f;
    boot(&f, NULL);
    TEST_ASSERT_EQUAL_INT64(0, send_cmd(&f, CTRL_REQ_RUN, 5.0f, 5.0f));
    run_ticks(&f, 500);
    /* the host restarts faster than the timeout: its old session stops, the new one
     * follows 30 ms after the old one's last heartbeat, then every 100 ms */
    run_past_host_heartbeat(&f);
    f.host_silent = true;
    run_ticks(&f, 30);
    for (int k = 0; k < 10; ++k) {
        heartbeat(&f, 0x0A0Au);
        run_ticks(&f, 100);
    }
    TEST_ASSERT_EQUAL_HEX32(0u, f.node.ctrl.sup.faults);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_RUN, state(&f));
    /* and once more after the old session went silent for longer than the timeout */
    run_ticks(&f, 400);
    TEST_ASSERT_TRUE((f.node.ctrl.sup.faults & CTRL_F_HOST_LOST) != 0u);
    f.al_cmd = 3u; /* the new host's counters start anywhere */
    heartbeat(&f, 0x0B0Bu);
    TEST_ASSERT_EQUAL_INT64(0, send_cmd(&f, CTRL_REQ_HOLD, 0.0f, 0.0f));
    TEST_ASSERT_EQUAL_UINT32(0u, f.node.session_conflicts);
    TEST_ASSERT_EQUAL_UINT32(0u, f.node.ctrl.sup.faults & CTRL_F_HOST_SESSION);
}

static void test_run_is_refused_without_a_host_heartbeat(void)
{
    static fix_t f;
    fix_init(&f, true);
    f.host_silent = true;
    f.enc_step = 0u;
    run_ticks(&f, 300);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, state(&f));
    TEST_ASSERT_EQUAL_INT64(0, send_cmd(&f, CTRL_REQ_RUN, 5.0f, 5.0f));
    run_ticks(&f, 10);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, state(&f));
    TEST_ASSERT_EQUAL_INT64(1, f.node.ctrl.cmd_rejected);
    TEST_ASSERT_EQUAL_INT64(0, f.node.ctrl.sup.faults); /* not driven: no HOST_LOST */
}

static void test_e2e_strict_channel_rules(void)
{
    static const rig_e2e_rx_spec_t spec[] = {{RIG_ID_HOST_CMD, 0u}, {RIG_ID_PLANT_ACCEL, 0u}};
    rig_e2e_rx_t rx;
    TEST_ASSERT_EQUAL_INT64(0, rig_e2e_rx_init(&rx, spec, 2));
    rig_e2e_rx_set_strict(&rx, 0);
    uint8_t b[8];
    const uint8_t seq[] = {5u, 6u, 9u, 10u, 10u, 11u};
    const int want[] = {0, 0, RIG_E2E_ERR_SEQ, 0, RIG_E2E_ERR_REPEAT, 0};
    for (size_t i = 0; i < sizeof seq; ++i) {
        cmd_frame(CTRL_REQ_HOLD, 0.0f, 0.0f, seq[i], b);
        TEST_ASSERT_EQUAL_INT64(want[i], rig_e2e_rx_accept(&rx, RIG_ID_HOST_CMD, b, 8, 0u));
    }
    TEST_ASSERT_EQUAL_INT64(1, rx.cnt.out_of_seq);
    TEST_ASSERT_EQUAL_INT64(0, rx.cnt.skipped);
    /* any counter: also a repeat; the counter is taken over */
    cmd_frame(CTRL_REQ_STOP, 0.0f, 0.0f, 11u, b);
    TEST_ASSERT_EQUAL_INT64(0, rig_e2e_rx_accept_any(&rx, RIG_ID_HOST_CMD, b, 8, 0u));
    cmd_frame(CTRL_REQ_HOLD, 0.0f, 0.0f, 12u, b);
    TEST_ASSERT_EQUAL_INT64(0, rig_e2e_rx_accept(&rx, RIG_ID_HOST_CMD, b, 8, 0u));
    b[4] ^= 1u; /* ...but never a bad CRC */
    TEST_ASSERT_EQUAL_INT64(RIG_E2E_ERR_CRC, rig_e2e_rx_accept_any(&rx, RIG_ID_HOST_CMD, b, 8, 0u));
    /* resync: the next frame on any counter */
    rig_e2e_rx_resync(&rx, 0);
    cmd_frame(CTRL_REQ_HOLD, 0.0f, 0.0f, 12u, b);
    TEST_ASSERT_EQUAL_INT64(0, rig_e2e_rx_accept(&rx, RIG_ID_HOST_CMD, b, 8, 0u));
    /* the default rule of the other channel: a jump is accepted, counted skipped */
    uint8_t al = 3u;
    const rig_accel_t ac = {.tick = 1u};
    rig_pack_accel(&ac, &al, b);
    TEST_ASSERT_EQUAL_INT64(1, rig_e2e_rx_accept(&rx, RIG_ID_PLANT_ACCEL, b, 8, 0u));
    al = 9u;
    rig_pack_accel(&ac, &al, b);
    TEST_ASSERT_EQUAL_INT64(1, rig_e2e_rx_accept(&rx, RIG_ID_PLANT_ACCEL, b, 8, 0u));
    TEST_ASSERT_EQUAL_INT64(1, rx.cnt.skipped);
}

/* ---- host lost ---- */

static void test_host_lost_ramps_to_a_stop_then_faults(void)
{
    static fix_t f;
    boot(&f, NULL);
    const ctrl_calib_t *k = &f.node.ctrl.cal;
    TEST_ASSERT_EQUAL_INT64(0, send_cmd(&f, CTRL_REQ_RUN, 10.0f, 10.0f));
    run_ticks(&f, 1500);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_RUN, state(&f));
    f.host_silent = true;
    int64_t detect_ms = -1;
    for (int ms = 0; ms < 1000 && detect_ms < 0; ++ms) {
        run_ticks(&f, 1);
        if ((f.node.ctrl.sup.faults & CTRL_F_HOST_LOST) != 0u) {
            detect_ms = (int64_t)(f.now_ms - f.hb_ms);
        }
    }
    /* detected one step after the timeout, in a controlled ramp at the calibrated rate */
    TEST_ASSERT_EQUAL_INT64(k->host_timeout_us / 1000u + 1u, detect_ms);
    printf("host lost: detected %d ms after the last heartbeat\n", (int)detect_ms);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_STOP, state(&f));
    TEST_ASSERT_TRUE(f.node.out.drive_enable);
    const float ref0 = f.node.ctrl.ramp.out;
    run_ticks(&f, 100);
    TEST_ASSERT_FLOAT_WITHIN(0.01f, k->host_lost_stop_rate_hz_s * 0.1f,
                             ref0 - f.node.ctrl.ramp.out);
    int stop_ms = 100;
    while (state(&f) == CTRL_STATE_STOP && stop_ms < 10000) {
        run_ticks(&f, 1);
        ++stop_ms;
    }
    /* at rest: FAULT, drive off; 10 Hz at 5 Hz/s takes 2 s */
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, state(&f));
    TEST_ASSERT_FALSE(f.node.out.drive_enable);
    TEST_ASSERT_INT_WITHIN(150, (int)(1000.0f * 10.0f / k->host_lost_stop_rate_hz_s), stop_ms);
    printf("host lost: at rest and FAULT %d ms after the detection (10 Hz)\n", stop_ms);
    /* the clear is refused while the host is lost, taken once it is back */
    TEST_ASSERT_EQUAL_INT64(0, send_cmd(&f, CTRL_REQ_CLEAR_FAULTS, 0.0f, 0.0f));
    run_ticks(&f, 1);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, state(&f));
    TEST_ASSERT_EQUAL_INT64(1, f.node.ctrl.sup.clear_refused);
    f.host_silent = false;
    run_ticks(&f, 100);
    TEST_ASSERT_EQUAL_INT64(0, send_cmd(&f, CTRL_REQ_CLEAR_FAULTS, 0.0f, 0.0f));
    run_ticks(&f, 1);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, state(&f));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_full_scale_survives_the_codec);
    RUN_TEST(test_run_at_the_highest_target_is_taken);
    RUN_TEST(test_first_stop_after_a_bridge_restart_is_taken);
    RUN_TEST(test_forged_estop_release_cannot_hide_real_estops);
    RUN_TEST(test_fault_mask_zero_cannot_mask_the_estop);
    RUN_TEST(test_replayed_run_after_a_stop_is_refused);
    RUN_TEST(test_flood_cannot_drop_a_stop_and_raises_cmd_rate);
    RUN_TEST(test_new_session_resyncs_without_accepting_replays);
    RUN_TEST(test_e2e_strict_channel_rules);
    RUN_TEST(test_two_live_sessions_are_a_fault_and_stop_the_resyncs);
    RUN_TEST(test_a_host_restart_is_no_session_conflict);
    RUN_TEST(test_run_is_refused_without_a_host_heartbeat);
    RUN_TEST(test_host_lost_ramps_to_a_stop_then_faults);
    return UNITY_END();
}
