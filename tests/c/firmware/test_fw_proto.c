/* Unit tests of firmware/protocol/rig_proto: round trips through the generated codec, range
 * clamping, non-finite values, bad raw values, encoder extension across the 32-bit wrap. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "rig_proto.h"

static void test_motor_round_trip_and_e2e(void **state)
{
    (void)state;
    uint8_t alive = 3u;
    uint8_t buf[8];
    const rig_motor_t m = {.drive_enable = true, .tick = 0xBEEF, .motor_voltage_V = -12.3456f};
    rig_pack_motor(&m, &alive, buf);
    assert_int_equal(alive, 4);
    assert_int_equal(rig_e2e_alive(buf), 3);
    assert_int_equal(buf[0], rig_e2e_frame_crc(RIG_ID_CTRL_MOTOR, buf));
    /* byte layout from the DBC: Tick at bits 16..31, voltage raw -12346 at bits 32..47 */
    assert_int_equal(buf[2], 0xEF);
    assert_int_equal(buf[3], 0xBE);
    const int16_t raw = (int16_t)(buf[4] | (buf[5] << 8));
    assert_int_equal(raw, -12346);
    assert_int_equal(buf[1] >> 4, 1); /* DriveEnable bit 12 */
    rig_motor_t d;
    assert_int_equal(rig_unpack_motor(buf, &d), 0);
    assert_true(d.drive_enable);
    assert_int_equal(d.tick, 0xBEEF);
    assert_float_equal(d.motor_voltage_V, -12.346f, 1e-5f);
}

static void test_motor_clamps_and_nan_is_zero(void **state)
{
    (void)state;
    uint8_t alive = 0u;
    uint8_t buf[8];
    rig_motor_t d;
    rig_motor_t m = {.drive_enable = true, .tick = 1, .motor_voltage_V = 1000.0f};
    rig_pack_motor(&m, &alive, buf);
    assert_int_equal(rig_unpack_motor(buf, &d), 0);
    assert_float_equal(d.motor_voltage_V, 24.0f, 1e-6f);
    m.motor_voltage_V = -INFINITY;
    rig_pack_motor(&m, &alive, buf);
    assert_int_equal(rig_unpack_motor(buf, &d), 0);
    assert_float_equal(d.motor_voltage_V, 0.0f, 1e-9f);
    m.motor_voltage_V = NAN;
    rig_pack_motor(&m, &alive, buf);
    assert_int_equal(rig_unpack_motor(buf, &d), 0);
    assert_float_equal(d.motor_voltage_V, 0.0f, 1e-9f);
}

static void test_enc_probe_signed_12_bit(void **state)
{
    (void)state;
    uint8_t alive = 0u;
    uint8_t buf[8];
    const rig_enc_probe_t m = {
        .encoder_low = 0x1ABCu, /* only the low 12 bits travel */
        .tick = 65535u,
        .probe_x_m = -700.5e-6f,
        .probe_y_m = 2.0e-3f, /* beyond the probe range: clamped to 1023.5 um */
    };
    rig_pack_enc_probe(&m, &alive, buf);
    rig_enc_probe_t d;
    assert_int_equal(rig_unpack_enc_probe(buf, &d), 0);
    assert_int_equal(d.encoder_low, 0xABC);
    assert_int_equal(d.tick, 65535);
    assert_float_equal(d.probe_x_m, -700.5e-6f, 1e-9f);
    assert_float_equal(d.probe_y_m, 1023.5e-6f, 1e-9f);
}

static void test_accel_thermo_heater_round_trip(void **state)
{
    (void)state;
    uint8_t alive = 0u;
    uint8_t buf[8];
    const rig_accel_t a = {.tick = 7, .accel_x_m_s2 = -490.5f, .accel_y_m_s2 = 0.0123f};
    rig_pack_accel(&a, &alive, buf);
    rig_accel_t ad;
    assert_int_equal(rig_unpack_accel(buf, &ad), 0);
    assert_int_equal(ad.tick, 7);
    assert_float_equal(ad.accel_x_m_s2, -490.5f, 0.002f);
    assert_float_equal(ad.accel_y_m_s2, 0.012f, 0.0021f);

    const rig_thermo_t t = {
        .tc_fault_b = true, .tick = 10, .temp_a_degc = 69.99f, .temp_b_degc = -5.0f};
    rig_pack_thermo(&t, &alive, buf);
    rig_thermo_t td;
    assert_int_equal(rig_unpack_thermo(buf, &td), 0);
    assert_false(td.tc_fault_a);
    assert_true(td.tc_fault_b);
    assert_float_equal(td.temp_a_degc, 69.99f, 0.0051f);
    assert_float_equal(td.temp_b_degc, -5.0f, 0.0051f);

    const rig_heater_t h = {.tick = 20, .duty_a = 0.5f, .duty_b = 1.7f};
    rig_pack_heater(&h, &alive, buf);
    rig_heater_t hd;
    assert_int_equal(rig_unpack_heater(buf, &hd), 0);
    assert_float_equal(hd.duty_a, 0.5f, 1e-4f);
    assert_float_equal(hd.duty_b, 1.0f, 1e-6f);
}

static void test_host_frames_and_range_errors(void **state)
{
    (void)state;
    uint8_t alive = 0u;
    uint8_t buf[8];
    const rig_host_cmd_t c = {
        .request = RIG_REQ_RUN, .target_speed_hz = 20.0f, .ramp_rate_hz_s = 0.8f};
    rig_pack_host_cmd(&c, &alive, buf);
    rig_host_cmd_t cd = {0};
    assert_int_equal(rig_unpack_host_cmd(buf, &cd), 0);
    assert_int_equal(cd.request, RIG_REQ_RUN);
    assert_float_equal(cd.target_speed_hz, 20.0f, 1e-4f);
    assert_float_equal(cd.ramp_rate_hz_s, 0.8f, 1e-4f);

    /* a raw request value the DBC does not define (bits 12..15 = 9) */
    buf[1] = (uint8_t)((buf[1] & 0x0Fu) | 0x90u);
    rig_host_cmd_t keep = {.request = 42};
    assert_int_equal(rig_unpack_host_cmd(buf, &keep), RIG_PROTO_ERR_RANGE);
    assert_int_equal(keep.request, 42); /* unchanged */

    const rig_setpoint_t s = {.enable_a = true, .tref_a_degc = 70.0f, .tref_b_degc = 30.0f};
    rig_pack_setpoint(&s, &alive, buf);
    rig_setpoint_t sd;
    assert_int_equal(rig_unpack_setpoint(buf, &sd), 0);
    assert_true(sd.enable_a);
    assert_false(sd.enable_b);
    assert_float_equal(sd.tref_a_degc, 70.0f, 1e-3f);
    /* set-point raw 100.00 degC (10000) is outside [20, 85] */
    buf[2] = 0x10;
    buf[3] = 0x27;
    assert_int_equal(rig_unpack_setpoint(buf, &sd), RIG_PROTO_ERR_RANGE);
    assert_int_equal(rig_unpack_setpoint(NULL, &sd), RIG_PROTO_ERR_ARG);
}

static void test_status_and_telemetry_round_trip(void **state)
{
    (void)state;
    uint8_t alive = 0u;
    uint8_t buf[8];
    const rig_ctrl_status_t st = {.state = 5, .faults = 0x0A05, .uptime_ms = 0xDEADBEEFu};
    rig_pack_ctrl_status(&st, &alive, buf);
    rig_ctrl_status_t std;
    assert_int_equal(rig_unpack_ctrl_status(buf, &std), 0);
    assert_int_equal(std.state, 5);
    assert_int_equal(std.faults, 0x0A05);
    assert_int_equal(std.uptime_ms, 0xDEADBEEFu);

    const rig_plant_status_t ps = {.contact = true, .tick = 5, .rx_crc = 200, .rx_other = 1};
    rig_pack_plant_status(&ps, &alive, buf);
    rig_plant_status_t psd;
    assert_int_equal(rig_unpack_plant_status(buf, &psd), 0);
    assert_true(psd.contact);
    assert_int_equal(psd.rx_crc, 200);
    assert_int_equal(psd.rx_other, 1);

    const rig_telem_vib_t v = {.amp_alpha_rad = 0.0234f, .amp_beta_rad = 1.0f, .revs = 9};
    rig_pack_telem_vib(&v, &alive, buf);
    rig_telem_vib_t vd;
    assert_int_equal(rig_unpack_telem_vib(buf, &vd), 0);
    assert_float_equal(vd.amp_alpha_rad, 0.0234f, 1e-6f);
    assert_float_equal(vd.amp_beta_rad, 6.5535f / 57.29578f, 1e-6f); /* clamped */

    const rig_telem_chamber_t ch = {
        .tref_a_degc = 70.0f, .tref_b_degc = 30.5f, .duty_a = 0.25f, .duty_b = 0.0f};
    rig_pack_telem_chamber(&ch, &alive, buf);
    rig_telem_chamber_t chd;
    assert_int_equal(rig_unpack_telem_chamber(buf, &chd), 0);
    assert_float_equal(chd.tref_a_degc, 70.0f, 0.006f);
    assert_float_equal(chd.tref_b_degc, 30.5f, 0.006f);
    assert_float_equal(chd.duty_a, 0.25f, 0.0002f);
}

static void test_schedule_frames_round_trip(void **state)
{
    (void)state;
    uint8_t alive = 0u;
    uint8_t buf[8];
    const rig_sched_entry_t e = {
        .table = 1, .index = 15, .count = 16, .speed_hz = 12.345f, .setpoint_degc = 69.99f};
    rig_pack_sched_entry(&e, &alive, buf);
    assert_int_equal(buf[0], rig_e2e_frame_crc(RIG_ID_HOST_SCHED_ENTRY, buf));
    /* layout: SpeedHz raw 12345 at bits 32..47, SetpointDegc raw 6999 at bits 48..63 */
    assert_int_equal(buf[4] | (buf[5] << 8), 12345);
    assert_int_equal(buf[6] | (buf[7] << 8), 6999);
    rig_sched_entry_t d;
    assert_int_equal(rig_unpack_sched_entry(buf, &d), 0);
    assert_int_equal(d.table, 1);
    assert_int_equal(d.index, 15);
    assert_int_equal(d.count, 16);
    assert_float_equal(d.speed_hz, 12.345f, 1e-6f);
    assert_float_equal(d.setpoint_degc, 69.99f, 1e-5f);
    /* clamped to the DBC range on packing; NaN goes out as the low end */
    const rig_sched_entry_t big = {.count = 40, .speed_hz = NAN, .setpoint_degc = 500.0f};
    rig_pack_sched_entry(&big, &alive, buf);
    assert_int_equal(rig_unpack_sched_entry(buf, &d), 0);
    assert_int_equal(d.count, 16);
    assert_float_equal(d.speed_hz, 0.0f, 0.0f);
    assert_float_equal(d.setpoint_degc, 100.0f, 1e-5f);
    /* a raw set-point below 20 degC is a range error */
    buf[6] = 0x10; /* raw 1000 = 10 degC */
    buf[7] = 0x03;
    assert_int_equal(rig_unpack_sched_entry(buf, &d), RIG_PROTO_ERR_RANGE);

    const rig_sched_commit_t c = {
        .op = 0, .table = 1, .follow_a = true, .follow_b = false, .count = 12, .checksum = 0xBEEF};
    rig_pack_sched_commit(&c, &alive, buf);
    rig_sched_commit_t dc;
    assert_int_equal(rig_unpack_sched_commit(buf, &dc), 0);
    assert_int_equal(dc.op, 0);
    assert_int_equal(dc.table, 1);
    assert_true(dc.follow_a);
    assert_false(dc.follow_b);
    assert_int_equal(dc.count, 12);
    assert_int_equal(dc.checksum, 0xBEEF);
    buf[2] = (uint8_t)(buf[2] | 0xF0u); /* Count raw 31: out of range */
    buf[3] = (uint8_t)(buf[3] | 0x01u);
    assert_int_equal(rig_unpack_sched_commit(buf, &dc), RIG_PROTO_ERR_RANGE);

    const rig_telem_sched_t t = {.on = true,
                                 .active_table = 1,
                                 .steady_valid = true,
                                 .rejected = true,
                                 .follow_b = true,
                                 .last_error = 11,
                                 .index = 7,
                                 .reject_count = 200,
                                 .entry_errors = 3,
                                 .setpoint_degc = 52.5f};
    rig_pack_telem_sched(&t, &alive, buf);
    rig_telem_sched_t dt;
    assert_int_equal(rig_unpack_telem_sched(buf, &dt), 0);
    assert_true(dt.on && dt.steady_valid && dt.rejected && dt.follow_b);
    assert_false(dt.ramp_valid || dt.follow_a);
    assert_int_equal(dt.active_table, 1);
    assert_int_equal(dt.last_error, 11);
    assert_int_equal(dt.index, 7);
    assert_int_equal(dt.reject_count, 200);
    assert_int_equal(dt.entry_errors, 3);
    assert_float_equal(dt.setpoint_degc, 52.5f, 1e-4f);
}

static void test_enc_extend_across_wrap(void **state)
{
    (void)state;
    uint32_t c = 0xFFFFFFF0u;
    /* forward across the 32-bit wrap, 50 counts per frame */
    uint32_t truth = c;
    for (int i = 0; i < 200; ++i) {
        truth += 50u;
        c = rig_enc_extend(c, (uint16_t)(truth & RIG_ENC_WIRE_MASK));
        assert_int_equal(c, truth);
    }
    /* backwards */
    for (int i = 0; i < 200; ++i) {
        truth -= 2047u;
        c = rig_enc_extend(c, (uint16_t)(truth & RIG_ENC_WIRE_MASK));
        assert_int_equal(c, truth);
    }
    assert_int_equal(rig_tick_diff(2, 65534), 4);
    assert_int_equal(rig_tick_diff(65534, 2), -4);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_motor_round_trip_and_e2e),
        cmocka_unit_test(test_motor_clamps_and_nan_is_zero),
        cmocka_unit_test(test_enc_probe_signed_12_bit),
        cmocka_unit_test(test_accel_thermo_heater_round_trip),
        cmocka_unit_test(test_host_frames_and_range_errors),
        cmocka_unit_test(test_status_and_telemetry_round_trip),
        cmocka_unit_test(test_enc_extend_across_wrap),
        cmocka_unit_test(test_schedule_frames_round_trip),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
