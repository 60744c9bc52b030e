/* Unit tests of firmware/protocol/rig_proto: round trips through the generated codec, range
 * clamping, non-finite values, bad raw values, encoder extension across the 32-bit wrap. */
#include <float.h>
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "unity.h"

#include "rig_proto.h"

static void test_motor_round_trip_and_e2e(void)
{
    uint8_t alive = 3u;
    uint8_t buf[8];
    const rig_motor_t m = {.drive_enable = true, .tick = 0xBEEF, .motor_voltage_V = -12.3456f};
    rig_pack_motor(&m, &alive, buf);
    TEST_ASSERT_EQUAL_INT64(4, alive);
    TEST_ASSERT_EQUAL_INT64(3, rig_e2e_alive(buf));
    TEST_ASSERT_EQUAL_INT64(rig_e2e_frame_crc(RIG_ID_CTRL_MOTOR, buf), buf[0]);
    /* byte layout from the DBC: Tick at bits 16..31, voltage raw -12346 at bits 32..47 */
    TEST_ASSERT_EQUAL_INT64(0xEF, buf[2]);
    TEST_ASSERT_EQUAL_INT64(0xBE, buf[3]);
    const int16_t raw = (int16_t)(buf[4] | (buf[5] << 8));
    TEST_ASSERT_EQUAL_INT64(-12346, raw);
    TEST_ASSERT_EQUAL_INT64(1, buf[1] >> 4); /* DriveEnable bit 12 */
    rig_motor_t d;
    TEST_ASSERT_EQUAL_INT64(0, rig_unpack_motor(buf, &d));
    TEST_ASSERT_TRUE(d.drive_enable);
    TEST_ASSERT_EQUAL_INT64(0xBEEF, d.tick);
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, -12.346f, d.motor_voltage_V);
}

static void test_motor_clamps_and_nan_is_zero(void)
{
    uint8_t alive = 0u;
    uint8_t buf[8];
    rig_motor_t d;
    rig_motor_t m = {.drive_enable = true, .tick = 1, .motor_voltage_V = 1000.0f};
    rig_pack_motor(&m, &alive, buf);
    TEST_ASSERT_EQUAL_INT64(0, rig_unpack_motor(buf, &d));
    /* the limit, to one float step (the codec's scale is not a power of two) */
    TEST_ASSERT_FLOAT_WITHIN(24.0f * FLT_EPSILON, 24.0f, d.motor_voltage_V);
    m.motor_voltage_V = -INFINITY;
    rig_pack_motor(&m, &alive, buf);
    TEST_ASSERT_EQUAL_INT64(0, rig_unpack_motor(buf, &d));
    TEST_ASSERT_FLOAT_WITHIN(1e-9f, 0.0f, d.motor_voltage_V);
    m.motor_voltage_V = NAN;
    rig_pack_motor(&m, &alive, buf);
    TEST_ASSERT_EQUAL_INT64(0, rig_unpack_motor(buf, &d));
    TEST_ASSERT_FLOAT_WITHIN(1e-9f, 0.0f, d.motor_voltage_V);
}

static void test_enc_probe_signed_12_bit(void)
{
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
    TEST_ASSERT_EQUAL_INT64(0, rig_unpack_enc_probe(buf, &d));
    TEST_ASSERT_EQUAL_INT64(0xABC, d.encoder_low);
    TEST_ASSERT_EQUAL_INT64(65535, d.tick);
    TEST_ASSERT_FLOAT_WITHIN(1e-9f, -700.5e-6f, d.probe_x_m);
    TEST_ASSERT_FLOAT_WITHIN(1e-9f, 1023.5e-6f, d.probe_y_m);
}

static void test_accel_thermo_heater_round_trip(void)
{
    uint8_t alive = 0u;
    uint8_t buf[8];
    const rig_accel_t a = {.tick = 263, /* the wire keeps the low 8 bits: 7 */
                           .accel_x_m_s2 = -490.5f,
                           .accel_y_m_s2 = 0.0123f,
                           .motor_current_A = -2.9991f};
    rig_pack_accel(&a, &alive, buf);
    rig_accel_t ad;
    TEST_ASSERT_EQUAL_INT64(0, rig_unpack_accel(buf, &ad));
    TEST_ASSERT_EQUAL_INT64(7, ad.tick);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, -490.5f, ad.accel_x_m_s2);        /* a 1/64 step */
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.015625f, ad.accel_y_m_s2);      /* nearest 1/64 */
    TEST_ASSERT_FLOAT_WITHIN(0.0011f, -2.9991f, ad.motor_current_A); /* 2 mA steps */
    const rig_accel_t big = {.accel_x_m_s2 = 600.0f, .motor_current_A = -9.0f};
    rig_pack_accel(&big, &alive, buf); /* clamped to the DBC ranges */
    TEST_ASSERT_EQUAL_INT64(0, rig_unpack_accel(buf, &ad));
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 511.984375f, ad.accel_x_m_s2);
    TEST_ASSERT_FLOAT_WITHIN(1e-6f, -4.096f, ad.motor_current_A);

    const rig_thermo_t t = {
        .tc_fault_b = true, .tick = 10, .temp_a_degc = 69.99f, .temp_b_degc = -5.0f};
    rig_pack_thermo(&t, &alive, buf);
    rig_thermo_t td;
    TEST_ASSERT_EQUAL_INT64(0, rig_unpack_thermo(buf, &td));
    TEST_ASSERT_FALSE(td.tc_fault_a);
    TEST_ASSERT_TRUE(td.tc_fault_b);
    TEST_ASSERT_FLOAT_WITHIN(0.0051f, 69.99f, td.temp_a_degc);
    TEST_ASSERT_FLOAT_WITHIN(0.0051f, -5.0f, td.temp_b_degc);

    const rig_heater_t h = {.tick = 20, .duty_a = 0.5f, .duty_b = 1.7f, .power_enable_b = true};
    rig_pack_heater(&h, &alive, buf);
    rig_heater_t hd;
    TEST_ASSERT_EQUAL_INT64(0, rig_unpack_heater(buf, &hd));
    TEST_ASSERT_FALSE(hd.power_enable_a);
    TEST_ASSERT_TRUE(hd.power_enable_b);
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 0.5f, hd.duty_a);
    TEST_ASSERT_FLOAT_WITHIN(1e-6f, 1.0f, hd.duty_b);
}

static void test_host_frames_and_range_errors(void)
{
    uint8_t alive = 0u;
    uint8_t buf[8];
    const rig_host_cmd_t c = {
        .request = CTRL_REQ_RUN, .target_speed_hz = 20.0f, .ramp_rate_hz_s = 0.8f};
    rig_pack_host_cmd(&c, &alive, buf);
    rig_host_cmd_t cd = {0};
    TEST_ASSERT_EQUAL_INT64(0, rig_unpack_host_cmd(buf, &cd));
    TEST_ASSERT_EQUAL_INT64(CTRL_REQ_RUN, cd.request);
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 20.0f, cd.target_speed_hz);
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 0.8f, cd.ramp_rate_hz_s);

    /* a raw request value the DBC does not define (bits 12..15 = 9) */
    buf[1] = (uint8_t)((buf[1] & 0x0Fu) | 0x90u);
    rig_host_cmd_t keep = {.request = 42};
    TEST_ASSERT_EQUAL_INT64(RIG_PROTO_ERR_RANGE, rig_unpack_host_cmd(buf, &keep));
    TEST_ASSERT_EQUAL_INT64(42, keep.request); /* unchanged */

    const rig_setpoint_t s = {.enable_a = true, .tref_a_degc = 70.0f, .tref_b_degc = 30.0f};
    rig_pack_setpoint(&s, &alive, buf);
    rig_setpoint_t sd;
    TEST_ASSERT_EQUAL_INT64(0, rig_unpack_setpoint(buf, &sd));
    TEST_ASSERT_TRUE(sd.enable_a);
    TEST_ASSERT_FALSE(sd.enable_b);
    TEST_ASSERT_FLOAT_WITHIN(1e-3f, 70.0f, sd.tref_a_degc);
    /* set-point raw 100.00 degC (10000) is outside [20, 85] */
    buf[2] = 0x10;
    buf[3] = 0x27;
    TEST_ASSERT_EQUAL_INT64(RIG_PROTO_ERR_RANGE, rig_unpack_setpoint(buf, &sd));
    TEST_ASSERT_EQUAL_INT64(RIG_PROTO_ERR_ARG, rig_unpack_setpoint(NULL, &sd));
}

static void test_status_and_telemetry_round_trip(void)
{
    uint8_t alive = 0u;
    uint8_t buf[8];
    const rig_ctrl_status_t st = {.state = 5, .faults = 0x81000A05u, .uptime_s = 0xBEEFu};
    rig_pack_ctrl_status(&st, &alive, buf);
    rig_ctrl_status_t std;
    TEST_ASSERT_EQUAL_INT64(0, rig_unpack_ctrl_status(buf, &std));
    TEST_ASSERT_EQUAL_INT64(5, std.state);
    TEST_ASSERT_EQUAL_INT64(0x81000A05u, std.faults);
    TEST_ASSERT_EQUAL_INT64(0xBEEFu, std.uptime_s);

    const rig_plant_status_t ps = {.contact = true, .tick = 5, .rx_crc = 200, .rx_other = 1};
    rig_pack_plant_status(&ps, &alive, buf);
    rig_plant_status_t psd;
    TEST_ASSERT_EQUAL_INT64(0, rig_unpack_plant_status(buf, &psd));
    TEST_ASSERT_TRUE(psd.contact);
    TEST_ASSERT_EQUAL_INT64(200, psd.rx_crc);
    TEST_ASSERT_EQUAL_INT64(1, psd.rx_other);

    const rig_telem_vib_t v = {.amp_alpha_rad = 0.0234f, .amp_beta_rad = 1.0f, .revs = 9};
    rig_pack_telem_vib(&v, &alive, buf);
    rig_telem_vib_t vd;
    TEST_ASSERT_EQUAL_INT64(0, rig_unpack_telem_vib(buf, &vd));
    TEST_ASSERT_FLOAT_WITHIN(1e-6f, 0.0234f, vd.amp_alpha_rad);
    TEST_ASSERT_FLOAT_WITHIN(1e-6f, 6.5535f / 57.29578f, vd.amp_beta_rad); /* clamped */

    const rig_telem_chamber_t ch = {
        .tref_a_degc = 70.0f, .tref_b_degc = 30.5f, .duty_a = 0.25f, .duty_b = 0.0f};
    rig_pack_telem_chamber(&ch, &alive, buf);
    rig_telem_chamber_t chd;
    TEST_ASSERT_EQUAL_INT64(0, rig_unpack_telem_chamber(buf, &chd));
    TEST_ASSERT_FLOAT_WITHIN(0.006f, 70.0f, chd.tref_a_degc);
    TEST_ASSERT_FLOAT_WITHIN(0.006f, 30.5f, chd.tref_b_degc);
    TEST_ASSERT_FLOAT_WITHIN(0.0002f, 0.25f, chd.duty_a);
}

static void test_schedule_frames_round_trip(void)
{
    uint8_t alive = 0u;
    uint8_t buf[8];
    const rig_sched_entry_t e = {
        .table = 1, .index = 15, .count = 16, .speed_hz = 12.345f, .setpoint_degc = 69.99f};
    rig_pack_sched_entry(&e, &alive, buf);
    TEST_ASSERT_EQUAL_INT64(rig_e2e_frame_crc(RIG_ID_HOST_SCHED_ENTRY, buf), buf[0]);
    /* layout: SpeedHz raw 12345 at bits 32..47, SetpointDegc raw 6999 at bits 48..63 */
    TEST_ASSERT_EQUAL_INT64(12345, buf[4] | (buf[5] << 8));
    TEST_ASSERT_EQUAL_INT64(6999, buf[6] | (buf[7] << 8));
    rig_sched_entry_t d;
    TEST_ASSERT_EQUAL_INT64(0, rig_unpack_sched_entry(buf, &d));
    TEST_ASSERT_EQUAL_INT64(1, d.table);
    TEST_ASSERT_EQUAL_INT64(15, d.index);
    TEST_ASSERT_EQUAL_INT64(16, d.count);
    TEST_ASSERT_FLOAT_WITHIN(1e-6f, 12.345f, d.speed_hz);
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, 69.99f, d.setpoint_degc);
    /* clamped to the DBC range on packing; NaN goes out as the low end */
    const rig_sched_entry_t big = {.count = 40, .speed_hz = NAN, .setpoint_degc = 500.0f};
    rig_pack_sched_entry(&big, &alive, buf);
    TEST_ASSERT_EQUAL_INT64(0, rig_unpack_sched_entry(buf, &d));
    TEST_ASSERT_EQUAL_INT64(16, d.count);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, d.speed_hz);
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, 100.0f, d.setpoint_degc);
    /* a raw set-point below 20 degC is a range error */
    buf[6] = 0x10; /* raw 1000 = 10 degC */
    buf[7] = 0x03;
    TEST_ASSERT_EQUAL_INT64(RIG_PROTO_ERR_RANGE, rig_unpack_sched_entry(buf, &d));

    const rig_sched_commit_t c = {
        .op = 0, .table = 1, .follow_a = true, .follow_b = false, .count = 12, .checksum = 0xBEEF};
    rig_pack_sched_commit(&c, &alive, buf);
    rig_sched_commit_t dc;
    TEST_ASSERT_EQUAL_INT64(0, rig_unpack_sched_commit(buf, &dc));
    TEST_ASSERT_EQUAL_INT64(0, dc.op);
    TEST_ASSERT_EQUAL_INT64(1, dc.table);
    TEST_ASSERT_TRUE(dc.follow_a);
    TEST_ASSERT_FALSE(dc.follow_b);
    TEST_ASSERT_EQUAL_INT64(12, dc.count);
    TEST_ASSERT_EQUAL_INT64(0xBEEF, dc.checksum);
    buf[2] = (uint8_t)(buf[2] | 0xF0u); /* Count raw 31: out of range */
    buf[3] = (uint8_t)(buf[3] | 0x01u);
    TEST_ASSERT_EQUAL_INT64(RIG_PROTO_ERR_RANGE, rig_unpack_sched_commit(buf, &dc));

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
    TEST_ASSERT_EQUAL_INT64(0, rig_unpack_telem_sched(buf, &dt));
    TEST_ASSERT_TRUE(dt.on && dt.steady_valid && dt.rejected && dt.follow_b);
    TEST_ASSERT_FALSE(dt.ramp_valid || dt.follow_a);
    TEST_ASSERT_EQUAL_INT64(1, dt.active_table);
    TEST_ASSERT_EQUAL_INT64(11, dt.last_error);
    TEST_ASSERT_EQUAL_INT64(7, dt.index);
    TEST_ASSERT_EQUAL_INT64(200, dt.reject_count);
    TEST_ASSERT_EQUAL_INT64(3, dt.entry_errors);
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 52.5f, dt.setpoint_degc);
}

static void test_enc_extend_across_wrap(void)
{
    uint32_t c = 0xFFFFFFF0u;
    /* forward across the 32-bit wrap, 50 counts per frame */
    uint32_t truth = c;
    for (int i = 0; i < 200; ++i) {
        truth += 50u;
        c = rig_enc_extend(c, (uint16_t)(truth & RIG_ENC_WIRE_MASK));
        TEST_ASSERT_EQUAL_INT64(truth, c);
    }
    /* backwards */
    for (int i = 0; i < 200; ++i) {
        truth -= 2047u;
        c = rig_enc_extend(c, (uint16_t)(truth & RIG_ENC_WIRE_MASK));
        TEST_ASSERT_EQUAL_INT64(truth, c);
    }
    TEST_ASSERT_EQUAL_INT64(4, rig_tick_diff(2, 65534));
    TEST_ASSERT_EQUAL_INT64(-4, rig_tick_diff(65534, 2));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_motor_round_trip_and_e2e);
    RUN_TEST(test_motor_clamps_and_nan_is_zero);
    RUN_TEST(test_enc_probe_signed_12_bit);
    RUN_TEST(test_accel_thermo_heater_round_trip);
    RUN_TEST(test_host_frames_and_range_errors);
    RUN_TEST(test_status_and_telemetry_round_trip);
    RUN_TEST(test_enc_extend_across_wrap);
    RUN_TEST(test_schedule_frames_round_trip);
    return UNITY_END();
}
