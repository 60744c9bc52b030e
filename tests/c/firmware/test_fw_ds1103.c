/* Unit tests of the DS1103-like board glue (firmware/boards/ds1103_like/ds_board.c) against a
 * simulated HAL: the test is the hardware. It sets the cycle timer, the encoder counter, the
 * ADC volts and the digital inputs, calls the timer interrupt (ds_board_tick /
 * ds_board_can_tick) when it wants the interrupt to fire, writes the host mailbox as an
 * asynchronous host would, and reads the DAC, PWM, digital outputs, watchdog and CAN mailbox
 * the board drove. A first-order motor turns the encoder in the local-I/O tests. */
#include <errno.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "unity.h"

#include "ds_board.h"
#include "whirl.h"

#define HZ        100000000u /* cycle timer: 100 MHz */
#define PERIOD    (HZ / 1000u)
#define MAX_FR    64
#define COUNTS    2000.0f /* [counts/rev] */
#define ADC_TC_25 2.5f    /* [V] 25 degC at 10 degC/V */

/* ---- the simulated board ---- */
static struct {
    uint32_t cycles;      /* [cycles] what ds_hal_cycles returns next */
    uint32_t exec_cycles; /* added after each read: the task's own execution time */
    uint32_t hz;
    uint32_t enc; /* 24-bit counter */
    float adc_V[DS_ADC_N];
    bool adc_fail[DS_ADC_N];
    uint32_t din;
    float dac_V;
    float pwm[DS_PWM_N];
    uint32_t dout;
    uint32_t kicks;
    int timer_rc;
    int timer_started;
    ds_can_frame_t rx[MAX_FR];
    int rx_n, rx_pos;
    ds_can_frame_t tx[MAX_FR];
    int tx_n;
    uint32_t rx_overruns;
    bool bus_off;
} hw;

int ds_hal_timer_start_1khz(void)
{
    ++hw.timer_started;
    return hw.timer_rc;
}
uint32_t ds_hal_cycles(void)
{
    const uint32_t t = hw.cycles;
    hw.cycles += hw.exec_cycles;
    return t;
}
uint32_t ds_hal_cycles_hz(void)
{
    return hw.hz;
}
uint32_t ds_hal_encoder_read(void)
{
    return hw.enc & 0xFFFFFFu;
}
int ds_hal_adc_read(ds_adc_ch_t ch, float *v_V)
{
    if (hw.adc_fail[ch]) {
        return -EIO;
    }
    *v_V = hw.adc_V[ch];
    return 0;
}
void ds_hal_dac_write_motor(float v_V)
{
    hw.dac_V = v_V;
}
void ds_hal_pwm_write(ds_pwm_ch_t ch, float duty)
{
    hw.pwm[ch] = duty;
}
uint32_t ds_hal_din_read(void)
{
    return hw.din;
}
void ds_hal_dout_write(uint32_t bits)
{
    hw.dout = bits;
}
void ds_hal_watchdog_kick(void)
{
    ++hw.kicks;
}
int ds_hal_can_send(const ds_can_frame_t *f)
{
    if (hw.tx_n >= MAX_FR) {
        return -ENOBUFS;
    }
    hw.tx[hw.tx_n++] = *f;
    return 0;
}
bool ds_hal_can_receive(ds_can_frame_t *f)
{
    if (hw.rx_pos >= hw.rx_n) {
        return false;
    }
    *f = hw.rx[hw.rx_pos++];
    return true;
}
uint32_t ds_hal_can_rx_overruns(void)
{
    return hw.rx_overruns;
}
bool ds_hal_can_bus_off(void)
{
    return hw.bus_off;
}

/* ---- the rig around it (local I/O) ---- */
static ds_board_t board;
static float motor_hz; /* [Hz] shaft speed */
static float enc_frac; /* [counts] fraction not yet counted */
static uint32_t ticks;

static void hw_reset(void)
{
    memset(&hw, 0, sizeof hw);
    hw.hz = HZ;
    hw.cycles = 0x7FFF0000u; /* the cycle timer wraps during the tests */
    hw.enc = 0xFFF000u;      /* so does the encoder counter */
    hw.adc_V[DS_ADC_TC_A] = ADC_TC_25;
    hw.adc_V[DS_ADC_TC_B] = ADC_TC_25;
    motor_hz = 0.0f;
    enc_frac = 0.0f;
    ticks = 0u;
}

/* One period of the rig: the motor follows the amplifier (24 V -> 12 Hz, 0.2 s lag), the
 * encoder counts, the thermocouples flicker by 0.01 degC; then the timer interrupt fires
 * `late` cycles after its nominal time. */
static void period(uint32_t late)
{
    const float motor_V = (hw.dout & DS_DOUT_DRIVE_ENABLE) ? hw.dac_V * 2.4f : 0.0f;
    motor_hz += (0.5f * motor_V - motor_hz) * (0.001f / 0.2f);
    enc_frac += motor_hz * COUNTS * 0.001f;
    const float whole = (float)(int32_t)enc_frac;
    hw.enc = (hw.enc + (uint32_t)(int32_t)whole) & 0xFFFFFFu;
    enc_frac -= whole;
    const float flicker = (ticks / 10u) % 2u ? 0.001f : 0.0f;
    hw.adc_V[DS_ADC_TC_A] = ADC_TC_25 + flicker;
    hw.adc_V[DS_ADC_TC_B] = ADC_TC_25 + flicker;
    const whirl_t wh = whirl(hw.enc);                   /* the rotor's probes and accelerometers */
    hw.adc_V[DS_ADC_PROBE_X] = wh.probe_x_m / 1.25e-4f; /* 8 V/mm */
    hw.adc_V[DS_ADC_PROBE_Y] = wh.probe_y_m / 1.25e-4f;
    hw.adc_V[DS_ADC_ACCEL_X] = wh.accel_x_m_s2 / 9.80665f; /* 1 g/V */
    hw.adc_V[DS_ADC_ACCEL_Y] = wh.accel_y_m_s2 / 9.80665f;
    hw.cycles = 0x7FFF0000u + (ticks + 1u) * PERIOD + late;
    ++ticks;
    ds_board_tick(&board);
}

static void periods(int n)
{
    for (int i = 0; i < n; ++i) {
        period(0u);
    }
}

/* The host's write protocol: seq_begin, the fields, seq_end. */
static void host_write(uint32_t seq, uint8_t request, float target_hz, float ramp_hz_s)
{
    board.mailbox.seq_begin = seq;
    board.mailbox.request = request;
    board.mailbox.target_hz = target_hz;
    board.mailbox.ramp_hz_s = ramp_hz_s;
    board.mailbox.has_setpoint = 0u;
    board.mailbox.seq_end = seq;
}

static void boot_local(void)
{
    hw_reset();
    TEST_ASSERT_EQUAL_INT64(0, ds_board_init(&board, NULL, NULL, false));
    TEST_ASSERT_EQUAL_INT64(1, hw.timer_started);
    periods(300);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, board.telem.state);
}

static void test_init_checks_and_safe_outputs(void)
{
    hw_reset();
    hw.dac_V = 5.0f;
    hw.dout = DS_DOUT_DRIVE_ENABLE;
    hw.pwm[DS_PWM_HEATER_A] = 1.0f;
    ds_board_cfg_t cfg;
    ds_board_cfg_default(&cfg);
    cfg.motor_V_per_dac_V = 0.0f;
    TEST_ASSERT_EQUAL_INT64(-EINVAL, ds_board_init(&board, &cfg, NULL, false));
    /* outputs safe before anything else, even when the configuration is refused */
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, hw.dac_V);
    TEST_ASSERT_EQUAL_INT64(0, hw.dout);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, hw.pwm[DS_PWM_HEATER_A]);
    TEST_ASSERT_EQUAL_INT64(0, hw.timer_started);
    hw.hz = 12345678u; /* not whole MHz: the microsecond clock would drift */
    TEST_ASSERT_EQUAL_INT64(-EINVAL, ds_board_init(&board, NULL, NULL, false));
    hw.hz = HZ;
    ctrl_calib_t cal;
    ctrl_calib_default(&cal);
    cal.v_max_V = -1.0f;
    TEST_ASSERT_EQUAL_INT64(-EINVAL, ds_board_init(&board, NULL, &cal, true));
    hw.timer_rc = -EBUSY;
    TEST_ASSERT_EQUAL_INT64(-EBUSY, ds_board_init(&board, NULL, NULL, false));
}

static void test_local_run_from_the_mailbox(void)
{
    boot_local();
    TEST_ASSERT_EQUAL_INT64(300, board.telem.ticks);
    TEST_ASSERT_EQUAL_INT64(300, hw.kicks); /* the watchdog: once per completed task */
    host_write(1u, CTRL_REQ_RUN, 5.0f, 5.0f);
    period(0u);
    TEST_ASSERT_EQUAL_INT64(1, board.telem.cmd_ack_seq);
    TEST_ASSERT_EQUAL_INT64(0, board.telem.cmd_ack_status);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_RUN, board.telem.state);
    periods(4000);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_RUN, board.telem.state);
    TEST_ASSERT_EQUAL_INT64(0, board.telem.faults);
    TEST_ASSERT_FLOAT_WITHIN(0.05f, 5.0f, motor_hz);
    TEST_ASSERT_FLOAT_WITHIN(0.05f, 5.0f, board.telem.speed_hz);
    /* the DAC carries the motor voltage through the amplifier gain */
    TEST_ASSERT_EQUAL_INT64(DS_DOUT_DRIVE_ENABLE, hw.dout);
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, board.out.motor_voltage_V / 2.4f, hw.dac_V);
    TEST_ASSERT_FLOAT_WITHIN(1e-6f, board.out.motor_voltage_V, board.telem.motor_voltage_V);
    TEST_ASSERT_EQUAL_INT64(0, board.telem.seq % 2u); /* consistent between interrupts */
    TEST_ASSERT_EQUAL_INT64(2u * board.telem.ticks, board.telem.seq);
    /* the command is applied once: the same sequence number again changes nothing */
    const uint32_t transitions = board.ctrl.sup.transitions;
    periods(10);
    TEST_ASSERT_EQUAL_INT64(transitions, board.ctrl.sup.transitions);
    TEST_ASSERT_EQUAL_INT64(0, board.telem.cmd_missed);
    TEST_ASSERT_EQUAL_INT64(0, board.telem.overruns);
    /* set-points only: request NONE */
    board.mailbox.seq_begin = 2u;
    board.mailbox.request = CTRL_REQ_NONE;
    board.mailbox.has_setpoint = 1u;
    board.mailbox.sp_enable[0] = 1u;
    board.mailbox.sp_enable[1] = 0u;
    board.mailbox.sp_tref_degc[0] = 40.0f;
    board.mailbox.sp_tref_degc[1] = 30.0f;
    board.mailbox.seq_end = 2u;
    periods(20);
    TEST_ASSERT_EQUAL_INT64(2, board.telem.cmd_ack_seq);
    TEST_ASSERT_TRUE(board.ctrl.ch[0].enabled);
    TEST_ASSERT_FALSE(board.ctrl.ch[1].enabled);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 40.0f, board.ctrl.ch[0].target_degc);
    TEST_ASSERT_TRUE(hw.pwm[DS_PWM_HEATER_A] > 0.0f); /* 15 K below: heating */
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, hw.pwm[DS_PWM_HEATER_B]);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, hw.pwm[DS_PWM_HEATER_A], board.telem.heater_duty[0]);
}

static void test_mailbox_write_in_progress_missed_and_refused(void)
{
    boot_local();
    /* the host has written seq_begin and part of the fields when the interrupt fires */
    board.mailbox.seq_begin = 1u;
    board.mailbox.request = CTRL_REQ_RUN;
    board.mailbox.target_hz = 3.0f;
    period(0u);
    TEST_ASSERT_EQUAL_INT64(0, board.telem.cmd_ack_seq);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, board.telem.state);
    board.mailbox.ramp_hz_s = 2.0f;
    board.mailbox.seq_end = 7u; /* a torn pair: begin 1, end 7 */
    period(0u);
    TEST_ASSERT_EQUAL_INT64(0, board.telem.cmd_ack_seq);
    TEST_ASSERT_EQUAL_INT64(2, board.telem.cmd_torn);
    board.mailbox.seq_begin = 7u; /* the write completes */
    period(0u);
    TEST_ASSERT_EQUAL_INT64(7, board.telem.cmd_ack_seq);
    TEST_ASSERT_EQUAL_INT64(6, board.telem.cmd_missed); /* 1..6 never seen complete */
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_RUN, board.telem.state);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 3.0f, board.ctrl.target_hz);
    /* three writes between two interrupts: the last one wins, two are missed */
    host_write(8u, CTRL_REQ_SET_SPEED, 4.0f, 2.0f);
    host_write(9u, CTRL_REQ_SET_SPEED, 5.0f, 2.0f);
    host_write(10u, CTRL_REQ_SET_SPEED, 6.0f, 2.0f);
    period(0u);
    TEST_ASSERT_EQUAL_INT64(10, board.telem.cmd_ack_seq);
    TEST_ASSERT_EQUAL_INT64(8, board.telem.cmd_missed);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 6.0f, board.ctrl.target_hz);
    TEST_ASSERT_EQUAL_INT64(0, board.telem.cmd_ack_status);
    /* a command the controller refuses is acknowledged with -EINVAL and changes nothing */
    host_write(11u, CTRL_REQ_SET_SPEED, 1000.0f, 2.0f);
    period(0u);
    TEST_ASSERT_EQUAL_INT64(11, board.telem.cmd_ack_seq);
    TEST_ASSERT_EQUAL_INT64(-EINVAL, board.telem.cmd_ack_status);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 6.0f, board.ctrl.target_hz);
}

static void test_encoder_extended_across_the_24_bit_wrap(void)
{
    boot_local();
    host_write(1u, CTRL_REQ_RUN, 8.0f, 10.0f);
    periods(3000); /* 8 Hz: 16 counts per period, the 24-bit counter wraps on the way */
    const uint32_t before = board.enc32;
    const uint32_t raw_before = hw.enc;
    periods(1000);
    const uint32_t moved = (hw.enc - raw_before) & 0xFFFFFFu;
    TEST_ASSERT_EQUAL_INT64(moved, board.enc32 - before);
    TEST_ASSERT_FLOAT_WITHIN(0.05f, 8.0f, board.telem.speed_hz);
    /* a counter that jumps backwards over the wrap counts backwards */
    board.enc_raw = 0x000005u;
    hw.enc = 0xFFFFFBu; /* 10 counts back across 0 */
    const uint32_t e0 = board.enc32;
    ds_board_tick(&board);
    TEST_ASSERT_EQUAL_INT64((uint32_t)(e0 - 10u), board.enc32);
}

static void test_hardwired_estop_and_clear(void)
{
    boot_local();
    host_write(1u, CTRL_REQ_RUN, 5.0f, 5.0f);
    periods(2000);
    TEST_ASSERT_TRUE(hw.dac_V > 0.1f);
    hw.din = DS_DIN_ESTOP;
    period(0u);
    /* the same interrupt: FAULT, every output off */
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, board.telem.state);
    TEST_ASSERT_TRUE((board.telem.faults & CTRL_F_ESTOP) != 0u);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, hw.dac_V);
    TEST_ASSERT_EQUAL_INT64(0, hw.dout);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, hw.pwm[DS_PWM_HEATER_A]);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, board.telem.motor_voltage_V);
    /* a clear while the loop is still open is refused, nothing moves */
    host_write(2u, CTRL_REQ_CLEAR_FAULTS, 0.0f, 0.0f);
    periods(5);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, board.telem.state);
    TEST_ASSERT_TRUE(board.ctrl.sup.clear_refused > 0u);
    hw.din = 0u;
    periods(5);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, board.telem.state); /* latched */
    TEST_ASSERT_EQUAL_INT64(0, hw.dout);
    host_write(3u, CTRL_REQ_CLEAR_FAULTS, 0.0f, 0.0f);
    periods(5);
    TEST_ASSERT_TRUE(board.telem.state != CTRL_STATE_FAULT);
    TEST_ASSERT_TRUE(board.telem.state != CTRL_STATE_RUN); /* a clear does not restart */
}

static void test_adc_failure_is_stale_sensors(void)
{
    boot_local();
    host_write(1u, CTRL_REQ_RUN, 3.0f, 5.0f);
    periods(500);
    hw.adc_fail[DS_ADC_PROBE_Y] = true;
    periods(50);
    TEST_ASSERT_TRUE(board.telem.adc_errors >= 50u);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, board.telem.state);
    TEST_ASSERT_TRUE((board.telem.faults & CTRL_F_SENSOR_STALE) != 0u);
    TEST_ASSERT_EQUAL_INT64(0, hw.dout);
}

static void test_timing_lateness_overruns_execution(void)
{
    boot_local();
    TEST_ASSERT_EQUAL_INT64(0, board.telem.overruns);
    TEST_ASSERT_EQUAL_INT64(0, board.telem.late_max_us);
    const uint64_t up0 = board.ctrl.uptime_us;
    const uint32_t now0 = board.now_us;
    /* the interrupt comes 0.4 ms late (jitter, no overrun), then on time */
    period(PERIOD * 4u / 10u);
    period(0u);
    TEST_ASSERT_EQUAL_INT64(400, board.telem.late_max_us);
    TEST_ASSERT_EQUAL_INT64(0, board.telem.overruns);
    /* two interrupts lost: the next entry is 3 periods after the previous one */
    ticks += 2u;
    period(0u);
    TEST_ASSERT_EQUAL_INT64(2, board.telem.overruns);
    TEST_ASSERT_EQUAL_INT64(2000, board.telem.late_max_us);
    /* the controller got the measured dt: 1.4 + 0.6 + 3 ms */
    TEST_ASSERT_EQUAL_INT64(5000, board.ctrl.uptime_us - up0);
    TEST_ASSERT_EQUAL_INT64(5000, board.now_us - now0);
    /* the task itself takes 0.3 ms, then 1.2 ms: execution time, and one overrun */
    hw.exec_cycles = PERIOD * 3u / 10u;
    period(0u);
    TEST_ASSERT_EQUAL_INT64(300, board.telem.exec_us);
    hw.exec_cycles = PERIOD * 12u / 10u;
    period(0u);
    TEST_ASSERT_EQUAL_INT64(1200, board.telem.exec_us);
    TEST_ASSERT_EQUAL_INT64(1200, board.telem.exec_max_us);
    TEST_ASSERT_EQUAL_INT64(3, board.telem.overruns);
    hw.exec_cycles = 0u;
    period(0u);
    TEST_ASSERT_EQUAL_INT64(0, board.telem.exec_us);
    TEST_ASSERT_EQUAL_INT64(1200, board.telem.exec_max_us);
}

/* ---- CAN variant: the plant is another node on the bus ---- */
static uint8_t al_enc, al_acc, al_th, al_st, al_cmd;
static uint16_t plant_tick;

static void put_rx(uint32_t id, const uint8_t b[8])
{
    TEST_ASSERT_TRUE(hw.rx_n < MAX_FR);
    hw.rx[hw.rx_n].id = id;
    hw.rx[hw.rx_n].dlc = 8u;
    memcpy(hw.rx[hw.rx_n].data, b, 8);
    ++hw.rx_n;
}

/* the plant's frames of one millisecond arrive in the mailbox, then the interrupt fires */
static void can_period(uint32_t late)
{
    uint8_t b[8];
    hw.tx_n = 0;
    if (plant_tick % 10u == 0u) {
        const rig_thermo_t th = {.tick = plant_tick,
                                 .temp_a_degc = 25.0f + 0.01f * (float)(plant_tick / 10u % 2u),
                                 .temp_b_degc = 25.0f + 0.01f * (float)(plant_tick / 10u % 2u)};
        rig_pack_thermo(&th, &al_th, b);
        put_rx(RIG_ID_PLANT_THERMO, b);
    }
    if (plant_tick % 10u == 5u) {
        const rig_plant_status_t st = {.tick = plant_tick};
        rig_pack_plant_status(&st, &al_st, b);
        put_rx(RIG_ID_PLANT_STATUS, b);
    }
    /* the current of the shaft's drag at the encoder's 2 Hz (the feed-forward's motor model:
     * b w + Tc w / (w + 0.5) over kt), so a drive holding 2 Hz sees a consistent back-EMF;
     * the rotor's probes and accelerometers (whirl.h) */
    const whirl_t wh = whirl(plant_tick * 4u);
    const rig_accel_t ac = {.tick = plant_tick,
                            .accel_x_m_s2 = wh.accel_x_m_s2,
                            .accel_y_m_s2 = wh.accel_y_m_s2,
                            .motor_current_A = 0.068f};
    rig_pack_accel(&ac, &al_acc, b);
    put_rx(RIG_ID_PLANT_ACCEL, b);
    const rig_enc_probe_t ep = {.encoder_low = (uint16_t)(plant_tick * 4u & RIG_ENC_WIRE_MASK),
                                .tick = plant_tick,
                                .probe_x_m = wh.probe_x_m,
                                .probe_y_m = wh.probe_y_m};
    rig_pack_enc_probe(&ep, &al_enc, b);
    put_rx(RIG_ID_PLANT_ENC_PROBE, b);
    ++plant_tick;
    hw.cycles = 0x7FFF0000u + (ticks + 1u) * PERIOD + late;
    ++ticks;
    ds_board_can_tick(&board);
    TEST_ASSERT_EQUAL_INT64(hw.rx_n, hw.rx_pos); /* the task drained the mailbox */
    hw.rx_n = hw.rx_pos = 0;
}

static int sent(uint32_t id, uint8_t out[8])
{
    int n = 0;
    for (int i = 0; i < hw.tx_n; ++i) {
        if (hw.tx[i].id == id) {
            memcpy(out, hw.tx[i].data, 8);
            ++n;
        }
    }
    return n;
}

static void test_can_variant(void)
{
    hw_reset();
    al_enc = al_acc = al_th = al_st = al_cmd = 0u;
    plant_tick = 100u;
    TEST_ASSERT_EQUAL_INT64(0, ds_board_init(&board, NULL, NULL, true));
    for (int i = 0; i < 300; ++i) {
        can_period(0u);
    }
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, board.telem.state);
    TEST_ASSERT_EQUAL_INT64(300, hw.kicks);
    uint8_t b[8];
    TEST_ASSERT_EQUAL_INT64(1, sent(RIG_ID_CTRL_MOTOR, b)); /* every tick */
    /* the host's heartbeat and RUN over CAN, among the plant's frames of the next period (no
     * RUN is taken from a host the controller does not hear) */
    uint8_t al_hb = 0u;
    const rig_host_heartbeat_t hb = {.session = 0xD5u};
    rig_pack_host_heartbeat(&hb, &al_hb, b);
    put_rx(RIG_ID_HOST_HEARTBEAT, b);
    const rig_host_cmd_t cmd = {
        .request = CTRL_REQ_RUN, .target_speed_hz = 2.0f, .ramp_rate_hz_s = 2.0f};
    rig_pack_host_cmd(&cmd, &al_cmd, b);
    put_rx(RIG_ID_HOST_CMD, b);
    can_period(0u);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_RUN, board.telem.state);
    for (int i = 0; i < 200; ++i) {
        can_period(0u);
    }
    rig_motor_t motor;
    TEST_ASSERT_EQUAL_HEX32(0u, board.telem.faults);
    TEST_ASSERT_EQUAL_INT64(1, sent(RIG_ID_CTRL_MOTOR, b));
    TEST_ASSERT_EQUAL_INT64(0, rig_unpack_motor(b, &motor));
    TEST_ASSERT_TRUE(motor.drive_enable);
    TEST_ASSERT_TRUE(motor.motor_voltage_V > 0.0f);
    /* two lost interrupts reach CTRL_TELEM_TIMING, with the controller's dropped frames */
    ticks += 2u;
    hw.rx_overruns = 3u;
    can_period(0u);
    TEST_ASSERT_EQUAL_INT64(2, board.telem.overruns);
    bool seen = false;
    for (int i = 0; i < 100 && !seen; ++i) {
        can_period(0u);
        if (sent(RIG_ID_CTRL_TELEM_TIMING, b) == 1) {
            rig_telem_timing_t t;
            TEST_ASSERT_EQUAL_INT64(0, rig_unpack_telem_timing(b, &t));
            TEST_ASSERT_EQUAL_INT64(2, t.overruns);
            TEST_ASSERT_EQUAL_INT64(2000, t.jitter_max_us);
            TEST_ASSERT_EQUAL_INT64(3, t.rxq_drops);
            seen = true;
        }
    }
    TEST_ASSERT_TRUE(seen);
    /* the hard-wired e-stop input: FAULT in the same interrupt, the motor frame says off */
    hw.din = DS_DIN_ESTOP;
    can_period(0u);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, board.telem.state);
    TEST_ASSERT_TRUE((board.telem.faults & CTRL_F_ESTOP) != 0u);
    TEST_ASSERT_EQUAL_INT64(1, sent(RIG_ID_CTRL_MOTOR, b));
    TEST_ASSERT_EQUAL_INT64(0, rig_unpack_motor(b, &motor));
    TEST_ASSERT_FALSE(motor.drive_enable);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, motor.motor_voltage_V);
    /* bus-off from the CAN controller reaches the fault logic */
    hw.din = 0u;
    hw.bus_off = true;
    can_period(0u);
    TEST_ASSERT_TRUE((board.node.ctrl.causes & CTRL_F_CAN_ERRORS) != 0u);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_init_checks_and_safe_outputs);
    RUN_TEST(test_local_run_from_the_mailbox);
    RUN_TEST(test_mailbox_write_in_progress_missed_and_refused);
    RUN_TEST(test_encoder_extended_across_the_24_bit_wrap);
    RUN_TEST(test_hardwired_estop_and_clear);
    RUN_TEST(test_adc_failure_is_stale_sensors);
    RUN_TEST(test_timing_lateness_overruns_execution);
    RUN_TEST(test_can_variant);
    return UNITY_END();
}
