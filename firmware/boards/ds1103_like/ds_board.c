/* The rig controller on a DS1103-like board: see ds_board.h. */
#include "ds_board.h"

#include <errno.h>
#include <string.h>

#include "ctrl_util.h"

#define ENC_MASK  ((1u << DS_HAL_ENCODER_BITS) - 1u)
#define ENC_SHIFT (32u - DS_HAL_ENCODER_BITS)

void ds_board_cfg_default(ds_board_cfg_t *cfg)
{
    cfg->probe_m_per_V = 1.25e-4f;    /* 8 V/mm probe driver */
    cfg->accel_m_s2_per_V = 9.80665f; /* 1 g/V */
    cfg->tc_degc_per_V = 10.0f;       /* 10 mV/degC amplifier */
    cfg->tc_offset_degc = 0.0f;
    cfg->motor_V_per_dac_V = 2.4f; /* +/-10 V DAC -> +/-24 V motor */
    cfg->tc_every_ticks = 10u;
    cfg->period_us = 1000u;
}

static bool cfg_ok(const ds_board_cfg_t *c)
{
    return ctrl_finite(c->probe_m_per_V) && ctrl_finite(c->accel_m_s2_per_V) &&
           ctrl_finite(c->tc_degc_per_V) && ctrl_finite(c->tc_offset_degc) &&
           ctrl_finite(c->motor_V_per_dac_V) && c->motor_V_per_dac_V > 0.0f &&
           c->tc_every_ticks >= 1u && c->period_us >= 100u && c->period_us <= 100000u;
}

static void outputs_safe(void)
{
    ds_hal_dac_write_motor(0.0f);
    ds_hal_dout_write(0u);
    ds_hal_pwm_write(DS_PWM_HEATER_A, 0.0f);
    ds_hal_pwm_write(DS_PWM_HEATER_B, 0.0f);
}

static int can_tx(void *user, uint32_t id, const uint8_t *data, uint8_t dlc)
{
    (void)user;
    ds_can_frame_t f = {.id = id, .dlc = dlc};
    memcpy(f.data, data, dlc <= 8u ? dlc : 8u);
    return ds_hal_can_send(&f);
}

int ds_board_init(ds_board_t *b, const ds_board_cfg_t *cfg, const ctrl_calib_t *cal,
                  bool can_variant)
{
    memset(b, 0, sizeof *b);
    outputs_safe();
    ds_board_cfg_default(&b->cfg);
    if (cfg != NULL) {
        if (!cfg_ok(cfg)) {
            return -EINVAL;
        }
        b->cfg = *cfg;
    }
    const uint32_t hz = ds_hal_cycles_hz();
    if (hz < 1000000u || hz % 1000000u != 0u) {
        return -EINVAL;
    }
    b->cycles_per_us = hz / 1000000u;
    b->can_variant = can_variant;
    ctrl_calib_t def;
    if (cal == NULL) {
        ctrl_calib_default(&def);
        cal = &def;
    }
    const rig_node_io_t io = {.tx = can_tx, .user = b};
    const int rc =
        can_variant ? rig_node_init(&b->node, cal, &io, false) : ctrl_init(&b->ctrl, cal);
    if (rc != 0) {
        return -EINVAL;
    }
    return ds_hal_timer_start_1khz();
}

/* Entry: dt since the previous entry, lateness, missed periods, the board clock. */
static float tick_enter(ds_board_t *b, uint32_t t0)
{
    const uint32_t period = b->cfg.period_us * b->cycles_per_us;
    float dt_s = (float)b->cfg.period_us * 1e-6f;
    if (b->started) {
        const uint32_t interval = t0 - b->last_entry;
        dt_s = (float)interval / (float)ds_hal_cycles_hz();
        if (interval > period) {
            const uint32_t late_us = (interval - period) / b->cycles_per_us;
            if (late_us > b->telem.late_max_us) {
                b->telem.late_max_us = late_us;
            }
        }
        if (interval > period + period / 2u) {
            /* entries that never happened: round(interval / period) - 1 */
            b->telem.overruns += (interval + period / 2u) / period - 1u;
        }
        const uint32_t cycles = b->rem_cycles + interval;
        b->now_us += cycles / b->cycles_per_us;
        b->rem_cycles = cycles % b->cycles_per_us;
    }
    b->started = true;
    b->last_entry = t0;
    return dt_s;
}

/* Exit: execution time, an over-long task, the watchdog. */
static void tick_leave(ds_board_t *b, uint32_t t0)
{
    const uint32_t exec_us = (ds_hal_cycles() - t0) / b->cycles_per_us;
    b->telem.exec_us = exec_us;
    if (exec_us > b->telem.exec_max_us) {
        b->telem.exec_max_us = exec_us;
    }
    if (exec_us > b->cfg.period_us) {
        ++b->telem.overruns;
    }
    ds_hal_watchdog_kick();
}

static void telemetry(ds_board_t *b, const ctrl_t *c, const ctrl_outputs_t *out)
{
    ds_telemetry_t *t = &b->telem;
    t->seq = t->seq + 1u; /* odd: being written */
    t->ticks = t->ticks + 1u;
    t->state = c->sup.state;
    t->faults = c->sup.faults;
    t->warnings = c->sup.warnings;
    t->speed_hz = c->speed_hz;
    t->vib_alpha_rad = c->vib.amp_alpha_rad;
    t->vib_beta_rad = c->vib.amp_beta_rad;
    t->motor_voltage_V = out->drive_enable ? out->motor_voltage_V : 0.0f;
    t->heater_duty[0] = out->heater_duty[0];
    t->heater_duty[1] = out->heater_duty[1];
    t->seq = t->seq + 1u; /* even: consistent */
}

/* 24-bit counter -> 32-bit count: add the signed difference since the last read. */
static uint32_t encoder_extend(ds_board_t *b)
{
    const uint32_t raw = ds_hal_encoder_read() & ENC_MASK;
    if (b->enc_have) {
        const int32_t delta = (int32_t)((raw - b->enc_raw) << ENC_SHIFT) >> ENC_SHIFT;
        b->enc32 += (uint32_t)delta;
    } else {
        b->enc32 = raw;
        b->enc_have = true;
    }
    b->enc_raw = raw;
    return b->enc32;
}

static bool adc(ds_board_t *b, ds_adc_ch_t ch, float gain, float offset, float *out)
{
    float v_V = 0.0f;
    if (ds_hal_adc_read(ch, &v_V) != 0 || !ctrl_finite(v_V)) {
        ++b->telem.adc_errors;
        return false;
    }
    *out = v_V * gain + offset;
    return true;
}

/* The mailbox's newest complete command into the inputs; returns its sequence number or 0. */
static uint32_t mailbox_take(ds_board_t *b, ctrl_inputs_t *in)
{
    ds_mailbox_t *m = &b->mailbox;
    /* the reverse of the host's order: seq_end, the fields, seq_begin */
    const uint32_t end = m->seq_end;
    const uint8_t request = m->request;
    const float target_hz = m->target_hz;
    const float ramp_hz_s = m->ramp_hz_s;
    const bool has_sp = m->has_setpoint != 0u;
    bool enable[CTRL_N_CHAMBERS];
    float tref[CTRL_N_CHAMBERS];
    for (int i = 0; i < CTRL_N_CHAMBERS; ++i) {
        enable[i] = m->sp_enable[i] != 0u;
        tref[i] = m->sp_tref_degc[i];
    }
    if (m->seq_begin != end) {
        ++b->telem.cmd_torn; /* the host is writing: take it on a later tick */
        return 0u;
    }
    if (end == 0u || end == b->last_seq) {
        return 0u;
    }
    b->telem.cmd_missed += end - b->last_seq - 1u;
    b->last_seq = end;
    if (request != CTRL_REQ_NONE) {
        in->cmd_new = true;
        in->cmd_request = request;
        in->cmd_target_hz = target_hz;
        in->cmd_ramp_hz_s = ramp_hz_s;
    }
    if (has_sp) {
        in->sp_new = true;
        for (int i = 0; i < CTRL_N_CHAMBERS; ++i) {
            in->sp_enable[i] = enable[i];
            in->sp_tref_degc[i] = tref[i];
        }
    }
    return end;
}

void ds_board_tick(ds_board_t *b)
{
    const uint32_t t0 = ds_hal_cycles();
    const float dt_s = tick_enter(b, t0);
    ctrl_inputs_t *in = &b->in;
    const ds_board_cfg_t *k = &b->cfg;

    in->encoder_count = encoder_extend(b);
    bool fresh = adc(b, DS_ADC_PROBE_X, k->probe_m_per_V, 0.0f, &in->probe_x_m);
    fresh = adc(b, DS_ADC_PROBE_Y, k->probe_m_per_V, 0.0f, &in->probe_y_m) && fresh;
    in->enc_new = fresh;
    in->sensors_fresh = fresh;
    in->accel_new = adc(b, DS_ADC_ACCEL_X, k->accel_m_s2_per_V, 0.0f, &in->accel_x_m_s2);
    in->accel_new =
        adc(b, DS_ADC_ACCEL_Y, k->accel_m_s2_per_V, 0.0f, &in->accel_y_m_s2) && in->accel_new;
    const uint32_t din = ds_hal_din_read();
    in->tc_new = false;
    if (++b->tc_phase >= k->tc_every_ticks) {
        b->tc_phase = 0u;
        bool tc_ok = adc(b, DS_ADC_TC_A, k->tc_degc_per_V, k->tc_offset_degc, &in->tc_degc[0]);
        tc_ok = adc(b, DS_ADC_TC_B, k->tc_degc_per_V, k->tc_offset_degc, &in->tc_degc[1]) && tc_ok;
        in->tc_new = tc_ok;
        in->thermo_fresh = tc_ok;
    }
    in->tc_flag[0] = (din & DS_DIN_TC_A_BAD) != 0u;
    in->tc_flag[1] = (din & DS_DIN_TC_B_BAD) != 0u;
    in->plant_alive = true; /* local I/O: no plant node to lose */
    in->estop = (din & DS_DIN_ESTOP) != 0u;

    const uint32_t rejected = b->ctrl.cmd_rejected;
    const uint32_t seq = mailbox_take(b, in);
    ctrl_step(&b->ctrl, in, dt_s, &b->out);
    in->cmd_new = false;
    in->sp_new = false;
    if (seq != 0u) {
        b->telem.cmd_ack_status = b->ctrl.cmd_rejected != rejected ? -EINVAL : 0;
        b->telem.cmd_ack_seq = seq;
    }

    const ctrl_outputs_t *o = &b->out;
    ds_hal_dac_write_motor(o->drive_enable ? o->motor_voltage_V / k->motor_V_per_dac_V : 0.0f);
    ds_hal_dout_write(o->drive_enable ? DS_DOUT_DRIVE_ENABLE : 0u);
    ds_hal_pwm_write(DS_PWM_HEATER_A, o->heater_duty[0]);
    ds_hal_pwm_write(DS_PWM_HEATER_B, o->heater_duty[1]);
    telemetry(b, &b->ctrl, o);
    tick_leave(b, t0);
}

void ds_board_can_tick(ds_board_t *b)
{
    const uint32_t t0 = ds_hal_cycles();
    const float dt_s = tick_enter(b, t0);
    rig_node_t *n = &b->node;
    ds_can_frame_t f;
    while (ds_hal_can_receive(&f)) {
        (void)rig_node_rx(n, f.id, f.data, f.dlc, b->now_us);
    }
    if ((ds_hal_din_read() & DS_DIN_ESTOP) != 0u) {
        rig_node_estop_input(n, b->now_us);
    }
    rig_node_set_bus_off(n, ds_hal_can_bus_off());
    rig_node_set_timing(n, b->telem.overruns, b->telem.late_max_us, ds_hal_can_rx_overruns());
    rig_node_step(n, b->now_us, dt_s);
    telemetry(b, &n->ctrl, &n->out);
    tick_leave(b, t0);
}
