#include "ctrl.h"

#include <stddef.h>
#include <string.h>

#include "ctrl_util.h"
#include "rig_bounds.h" /* the DBC's signal ranges (generated) */

#define TWO_PI 6.28318531f

void ctrl_calib_default(ctrl_calib_t *cal)
{
    *cal = (ctrl_calib_t){
        .est = {.counts_per_rev = 2000.0f, .pole_rad_s = 60.0f, .resync_counts = 1000.0f},
        .vib = {.probe_height_m = 0.03f, .counts_per_rev = 2000.0f, .window_timeout_s = 2.0f},
        .chamber =
            {
                .kp_W_K = 30.0f,
                .ki_W_K_s = 3.75f,
                .heater_max_W = 450.0f,
                .model_C_J_K = 40.0f,
                .model_G_W_K = 5.0f,
                .ambient_degc = 25.0f,
                .ref_tau_s = 8.0f,
                .ref_rate_up = 2.0f,
                .ref_rate_dn = 1.0f,
                .meas_lag_s = 0.7f,
                .fast_tau_s = 1.0f,
                .fast_headroom_up = 0.8f,
                .fast_headroom_dn = 1.0f,
                .tref_min_degc = RIG_HOST_SETPOINT_TREF_A_MIN,
                .tref_max_degc = RIG_HOST_SETPOINT_TREF_A_MAX,
                .tc_min_degc = -20.0f,
                .tc_max_degc = 150.0f,
                .tc_frozen_s = 5.0f,
                .tc_bad_limit = 10u,
            },
        .speed_kp_V_Hz = 1.5f,
        .speed_ki_V_Hz_s = 6.0f,
        .v_max_V = RIG_CTRL_MOTOR_MOTOR_VOLTAGE_MAX, /* the drive's full scale */
        .motor_R_ohm = 2.0f,
        .motor_kt_N_m_A = 0.045f,
        .motor_ke_V_s_rad = 0.045f,
        .motor_J_kg_m2 = 366e-6f,
        .motor_b_N_m_s = 2e-5f,
        .motor_Tc_N_m = 3e-3f,
        .motor_w0_rad_s = 0.5f,
        .max_target_hz = RIG_HOST_CMD_TARGET_SPEED_MAX,
        .max_ramp_hz_s = RIG_HOST_CMD_RAMP_RATE_MAX,
        .stop_rate_hz_s = 2.0f,
        .stopped_hz = 0.3f,
        .overspeed_hz = 25.0f,
        .overtemp_degc = 90.0f,
        .vib_limit_rad = 0.0314f, /* 1.8 deg: below the probe range (1 mm / 0.03 m = 1.9 deg) */
        .can_err_limit = 20.0f,
        .can_err_leak_1_s = 10.0f,
        .boot_min_s = 0.1f,
        .nonfinite_limit = 20u,
        .fault_mask = CTRL_F_ALL,
        .sched_speed_max_hz = RIG_HOST_SCHED_ENTRY_SPEED_HZ_MAX,
        .sched_hyst_hz = 0.05f, /* ~5x the estimator's noise; below the planner's 0.08 Hz step */
        .host_timeout_us = 300000u,       /* 3 heartbeats of 100 ms */
        .host_lost_stop_rate_hz_s = 5.0f, /* 24 Hz to rest in 4.8 s, 1/12 of the drive's best */
        /* the DBC's bus budget of the host frames: HOST_CMD, HOST_SETPOINT, HOST_SCHED_COMMIT
         * 10 Hz each, HOST_SCHED_ENTRY 50 Hz (firmware/README.md, bus-load budget) */
        .host_cmd_rate_hz = 80.0f,
        .host_cmd_burst = 40.0f, /* a whole 2 x 16-entry schedule transfer + slack */
        /* motor and heater protection: why each value, firmware/README.md "Protection" */
        .motor_L_H = 1.0e-3f,
        .emf_tau_s = 0.005f,
        .speed_plaus_hz = 0.3f,
        .speed_plaus_s = 0.005f,
        .following_hz = 1.0f,
        .following_s = 0.02f,
        .overspeed_emf_hz = 24.6f,
        .overcurrent_A = 2.7f,
        .overcurrent_s = 0.01f,
        .current_limit_A = 2.5f,
        .i2t_rated_A = 1.5f,
        .i2t_tau_s = 10.0f,
        .load_tau_s = 0.02f,
        .load_excess_N_m = 0.025f,
        .load_s = 0.01f,
        .heater_delay_s = 0.3f,
        .heater_tc_lag_s = 0.4f,
        .heater_corr_1_s = 5.0f,
        .heater_fail_K = 0.5f,
        .heater_stuck_K = 0.25f,
        .chamber_xcheck_K = 2.0f,
        .heater_hold_s = 0.02f,
        .heater_settle_s = 2.0f,
        /* sensor plausibility: why each value, firmware/README.md "Protection" */
        .probe_range_m = 0.99975e-3f, /* the 1 mm range end, less half a wire step */
        .probe_acc_max_m_s2 = 300.0f,
        .accel_range_m_s2 = 490.0f, /* +/- 50 g */
        .accel_mean_tau_s = 0.1f,
        .accel_mean_max_m_s2 = 5.0f,
        .sensor_stuck_min_hz = 2.0f,
        .sensor_stuck_s = 0.05f,
        .sensor_range_s = 0.002f,
        .centre_limit_m = 0.1e-3f,
        .centre_thermal_ratio = 1.33f,
        .overrun_limit = 10.0f,
        .overrun_leak_1_s = 10.0f,
    };
}

motor_guard_cfg_t ctrl_motor_guard_cfg(const ctrl_calib_t *k)
{
    return (motor_guard_cfg_t){.R_ohm = k->motor_R_ohm,
                               .L_H = k->motor_L_H,
                               .ke_V_s_rad = k->motor_ke_V_s_rad,
                               .emf_tau_s = k->emf_tau_s,
                               .plaus_hz = k->speed_plaus_hz,
                               .plaus_s = k->speed_plaus_s,
                               .follow_hz = k->following_hz,
                               .follow_s = k->following_s,
                               .overspeed_emf_hz = k->overspeed_emf_hz,
                               .overcurrent_A = k->overcurrent_A,
                               .overcurrent_s = k->overcurrent_s,
                               .ilimit_A = k->current_limit_A,
                               .i2t_rated_A = k->i2t_rated_A,
                               .i2t_tau_s = k->i2t_tau_s,
                               .kt_N_m_A = k->motor_kt_N_m_A,
                               .J_kg_m2 = k->motor_J_kg_m2,
                               .b_N_m_s = k->motor_b_N_m_s,
                               .Tc_N_m = k->motor_Tc_N_m,
                               .w0_rad_s = k->motor_w0_rad_s,
                               .load_tau_s = k->load_tau_s,
                               .load_excess_N_m = k->load_excess_N_m,
                               .load_s = k->load_s};
}

heater_guard_cfg_t ctrl_heater_guard_cfg(const ctrl_calib_t *k)
{
    return (heater_guard_cfg_t){.model_C_J_K = k->chamber.model_C_J_K,
                                .model_G_W_K = k->chamber.model_G_W_K,
                                .heater_max_W = k->chamber.heater_max_W,
                                .ambient_degc = k->chamber.ambient_degc,
                                .delay_s = k->heater_delay_s,
                                .tc_lag_s = k->heater_tc_lag_s,
                                .corr_1_s = k->heater_corr_1_s,
                                .fail_K = k->heater_fail_K,
                                .stuck_K = k->heater_stuck_K,
                                .xcheck_K = k->chamber_xcheck_K,
                                .hold_s = k->heater_hold_s,
                                .settle_s = k->heater_settle_s};
}

sensor_guard_cfg_t ctrl_sensor_guard_cfg(const ctrl_calib_t *k)
{
    return (sensor_guard_cfg_t){.probe_range_m = k->probe_range_m,
                                .probe_acc_max_m_s2 = k->probe_acc_max_m_s2,
                                .accel_range_m_s2 = k->accel_range_m_s2,
                                .accel_mean_tau_s = k->accel_mean_tau_s,
                                .accel_mean_max_m_s2 = k->accel_mean_max_m_s2,
                                .stuck_min_hz = k->sensor_stuck_min_hz,
                                .stuck_s = k->sensor_stuck_s,
                                .range_s = k->sensor_range_s};
}

tsched_cfg_t ctrl_sched_cfg(const ctrl_calib_t *cal)
{
    return (tsched_cfg_t){.speed_max_hz = cal->sched_speed_max_hz,
                          .hyst_hz = cal->sched_hyst_hz,
                          .sp_min_degc = cal->chamber.tref_min_degc,
                          .sp_max_degc = cal->chamber.tref_max_degc};
}

/* The calibration's range rules, one table entry per float field: its offset and its rule
 * (finite, finite and >= 0, finite and > 0). The modules' own checks (motor_guard_cfg_check,
 * heater_guard_cfg_check, sensor_guard_cfg_check, chamber_cfg_check_fast, tsched_cfg_check)
 * hold for every calibration this accepts (test_fw_ctrl.c checks it field by field), so the
 * image needs none of them; a table costs 2 bytes a field where a comparison chain costs
 * 10-20 on the Cortex-M4F. */
#define CAL_FINITE       0u
#define CAL_NONNEG       1u
#define CAL_POS          2u
#define CAL(rule, field) ((uint16_t)(offsetof(ctrl_calib_t, field) | (rule) << 14))
static const uint16_t CAL_RULES[] = {
    CAL(CAL_POS, est.counts_per_rev),
    CAL(CAL_POS, est.pole_rad_s),
    CAL(CAL_POS, est.resync_counts),
    CAL(CAL_POS, vib.probe_height_m),
    CAL(CAL_POS, vib.counts_per_rev),
    CAL(CAL_POS, vib.window_timeout_s),
    CAL(CAL_NONNEG, chamber.kp_W_K),
    CAL(CAL_NONNEG, chamber.ki_W_K_s),
    CAL(CAL_POS, chamber.heater_max_W),
    CAL(CAL_POS, chamber.model_C_J_K),
    CAL(CAL_POS, chamber.model_G_W_K),
    CAL(CAL_FINITE, chamber.ambient_degc),
    CAL(CAL_POS, chamber.ref_tau_s),
    CAL(CAL_POS, chamber.ref_rate_up),
    CAL(CAL_POS, chamber.ref_rate_dn),
    CAL(CAL_NONNEG, chamber.meas_lag_s),
    CAL(CAL_POS, chamber.fast_tau_s),
    CAL(CAL_POS, chamber.fast_headroom_up),
    CAL(CAL_POS, chamber.fast_headroom_dn),
    CAL(CAL_NONNEG, chamber.tref_min_degc),
    CAL(CAL_FINITE, chamber.tref_max_degc),
    CAL(CAL_POS, sched_speed_max_hz),
    CAL(CAL_NONNEG, sched_hyst_hz),
    CAL(CAL_FINITE, chamber.tc_frozen_s),
    CAL(CAL_FINITE, speed_kp_V_Hz),
    CAL(CAL_FINITE, speed_ki_V_Hz_s),
    CAL(CAL_POS, v_max_V),
    CAL(CAL_POS, motor_R_ohm),
    CAL(CAL_POS, motor_kt_N_m_A),
    CAL(CAL_POS, motor_ke_V_s_rad),
    CAL(CAL_NONNEG, motor_J_kg_m2),
    CAL(CAL_NONNEG, motor_b_N_m_s),
    CAL(CAL_NONNEG, motor_Tc_N_m),
    CAL(CAL_POS, motor_w0_rad_s),
    CAL(CAL_POS, max_target_hz),
    CAL(CAL_POS, max_ramp_hz_s),
    CAL(CAL_POS, stop_rate_hz_s),
    CAL(CAL_POS, stopped_hz),
    CAL(CAL_POS, overspeed_hz),
    CAL(CAL_POS, overtemp_degc),
    CAL(CAL_POS, vib_limit_rad),
    CAL(CAL_POS, can_err_limit),
    CAL(CAL_NONNEG, can_err_leak_1_s),
    CAL(CAL_NONNEG, boot_min_s),
    CAL(CAL_POS, host_lost_stop_rate_hz_s),
    CAL(CAL_POS, host_cmd_rate_hz),
    CAL(CAL_FINITE, host_cmd_burst),
    CAL(CAL_NONNEG, motor_L_H),
    CAL(CAL_POS, emf_tau_s),
    CAL(CAL_POS, speed_plaus_hz),
    CAL(CAL_NONNEG, speed_plaus_s),
    CAL(CAL_POS, following_hz),
    CAL(CAL_NONNEG, following_s),
    CAL(CAL_POS, overspeed_emf_hz),
    CAL(CAL_POS, overcurrent_A),
    CAL(CAL_NONNEG, overcurrent_s),
    CAL(CAL_POS, current_limit_A),
    CAL(CAL_POS, i2t_rated_A),
    CAL(CAL_POS, i2t_tau_s),
    CAL(CAL_POS, load_tau_s),
    CAL(CAL_POS, load_excess_N_m),
    CAL(CAL_NONNEG, load_s),
    CAL(CAL_NONNEG, heater_delay_s),
    CAL(CAL_POS, heater_tc_lag_s),
    CAL(CAL_NONNEG, heater_corr_1_s),
    CAL(CAL_POS, heater_fail_K),
    CAL(CAL_POS, heater_stuck_K),
    CAL(CAL_POS, chamber_xcheck_K),
    CAL(CAL_NONNEG, heater_hold_s),
    CAL(CAL_NONNEG, heater_settle_s),
    CAL(CAL_POS, probe_range_m),
    CAL(CAL_POS, probe_acc_max_m_s2),
    CAL(CAL_POS, accel_range_m_s2),
    CAL(CAL_POS, accel_mean_tau_s),
    CAL(CAL_POS, accel_mean_max_m_s2),
    CAL(CAL_POS, sensor_stuck_min_hz),
    CAL(CAL_POS, sensor_stuck_s),
    CAL(CAL_POS, sensor_range_s),
    CAL(CAL_POS, centre_limit_m),
    CAL(CAL_POS, centre_thermal_ratio),
    CAL(CAL_POS, overrun_limit),
    CAL(CAL_NONNEG, overrun_leak_1_s),
};

int ctrl_calib_check(const ctrl_calib_t *c)
{
    for (unsigned i = 0; i < sizeof CAL_RULES / sizeof CAL_RULES[0]; ++i) {
        float v;
        memcpy(&v, (const unsigned char *)c + (CAL_RULES[i] & 0x3FFFu), sizeof v);
        const unsigned rule = (unsigned)CAL_RULES[i] >> 14;
        if (!ctrl_finite(v) || (rule == CAL_NONNEG && v < 0.0f) || (rule == CAL_POS && v <= 0.0f)) {
            return -RIG_EINVAL;
        }
    }
    const chamber_cfg_t *h = &c->chamber;
    const bool ok =
        c->est.pole_rad_s < 300.0f && h->fast_headroom_up <= 1.0f && h->fast_headroom_dn <= 1.0f &&
        c->sched_speed_max_hz <= 65.535f && c->sched_hyst_hz < 1.0f &&
        h->tref_max_degc <= 655.35f && h->tref_min_degc < h->tref_max_degc &&
        h->tc_min_degc < h->tc_max_degc && h->tc_bad_limit > 0u &&
        c->max_target_hz < c->overspeed_hz && c->max_target_hz <= RIG_HOST_CMD_TARGET_SPEED_MAX &&
        c->max_target_hz < c->overspeed_emf_hz && c->max_ramp_hz_s <= RIG_HOST_CMD_RAMP_RATE_MAX &&
        c->v_max_V <= RIG_CTRL_MOTOR_MOTOR_VOLTAGE_MAX && c->nonfinite_limit > 0u &&
        c->host_timeout_us >= 2000u && c->host_timeout_us < 0x80000000u &&
        c->host_cmd_burst >= 1.0f && c->current_limit_A < c->overcurrent_A;
    return ok ? 0 : -RIG_EINVAL;
}

static void derive_cfgs(ctrl_t *c)
{
    c->mguard_cfg = ctrl_motor_guard_cfg(&c->cal);
    c->hguard_cfg = ctrl_heater_guard_cfg(&c->cal);
    c->sguard_cfg = ctrl_sensor_guard_cfg(&c->cal);
    c->sched_cfg = ctrl_sched_cfg(&c->cal);
}

/* Take a calibration that passes ctrl_calib_check; leave c->cal as it is otherwise. */
static int take_calib(ctrl_t *c, const ctrl_calib_t *cal)
{
    if (cal == NULL || ctrl_calib_check(cal) != 0) {
        return -RIG_EINVAL;
    }
    c->cal = *cal;
    return 0;
}

int ctrl_set_calib(ctrl_t *c, const ctrl_calib_t *cal)
{
    const int rc = take_calib(c, cal);
    if (rc == 0) {
        derive_cfgs(c);
    }
    return rc;
}

int ctrl_init(ctrl_t *c, const ctrl_calib_t *cal)
{
    *c = (ctrl_t){0};
    const int rc = take_calib(c, cal);
    if (rc != 0) { /* a controller that runs safe defaults, and says so */
        ctrl_calib_default(&c->cal);
    }
    derive_cfgs(c);
    supervisor_init(&c->sup);
    speed_est_reset(&c->est);
    vibmon_init(&c->vib);
    tsched_init(&c->sched);
    motor_guard_init(&c->mguard);
    heater_guard_init(&c->hguard);
    sensor_guard_init(&c->sguard);
    for (int i = 0; i < CTRL_N_CHAMBERS; ++i) {
        chamber_init(&c->ch[i]);
    }
    c->ramp.rate = 1.0f;
    ramp_reset(&c->ramp, 0.0f);
    pi_reset(&c->speed_pi, 0.0f, 0.0f);
    c->ramp_hz_s = 1.0f;
    return rc;
}

/* uptime_us / 1000 modulo 2^32, by long division in 16-bit digits: four 32-bit divisions
 * (one instruction each on a Cortex-M4) instead of a 64-bit library division per tick. */
uint32_t ctrl_uptime_ms(const ctrl_t *c)
{
    uint32_t rem = 0u;
    uint32_t ms = 0u;
    for (int shift = 48; shift >= 0; shift -= 16) {
        const uint32_t digit = rem << 16 | (uint32_t)(c->uptime_us >> shift & 0xFFFFu);
        ms = ms << 16 | digit / 1000u; /* digit < 1000 * 2^16: the quotient fits 16 bits */
        rem = digit % 1000u;
    }
    return ms;
}

/* Host command: returns the request the supervisor sees (NONE if refused). */
static uint8_t take_command(ctrl_t *c, const ctrl_inputs_t *in)
{
    if (!in->cmd_new) {
        return CTRL_REQ_NONE;
    }
    const uint8_t r = in->cmd_request;
    if (r > CTRL_REQ_SET_SPEED) {
        ctrl_inc(&c->cmd_rejected);
        return CTRL_REQ_NONE;
    }
    if ((r == CTRL_REQ_RUN || r == CTRL_REQ_SET_SPEED) && in->host_lost) {
        ctrl_inc(&c->cmd_rejected); /* no start without a live host */
        return CTRL_REQ_NONE;
    }
    if (r == CTRL_REQ_RUN || r == CTRL_REQ_SET_SPEED) {
        /* The limits are compared at the frame's resolution: a value within half a step of
         * a limit is the limit (a host that sends the limit itself is never refused). */
        const float t = in->cmd_target_hz;
        const float a = in->cmd_ramp_hz_s;
        const float t_max = c->cal.max_target_hz + 0.5f * RIG_HOST_CMD_TARGET_SPEED_RES;
        const float a_max = c->cal.max_ramp_hz_s + 0.5f * RIG_HOST_CMD_RAMP_RATE_RES;
        if (!ctrl_finite(t) || t < 0.0f || t > t_max || !ctrl_finite(a) || a <= 0.0f || a > a_max) {
            ctrl_inc(&c->cmd_rejected);
            return CTRL_REQ_NONE;
        }
        c->target_hz = ctrl_clampf(t, 0.0f, c->cal.max_target_hz);
        c->ramp_hz_s = ctrl_clampf(a, 0.0f, c->cal.max_ramp_hz_s);
    }
    return r;
}

static void take_setpoints(ctrl_t *c, const ctrl_inputs_t *in)
{
    if (!in->sp_new) {
        return;
    }
    for (int i = 0; i < CTRL_N_CHAMBERS; ++i) {
        if (chamber_set(&c->ch[i], &c->cal.chamber, in->sp_enable[i], in->sp_tref_degc[i]) != 0) {
            ctrl_inc(&c->cmd_rejected);
        }
    }
}

int ctrl_sched_entry(ctrl_t *c, uint8_t table, uint8_t index, uint8_t count, float speed_hz,
                     float setpoint_degc)
{
    return tsched_entry(&c->sched, table, index, count, speed_hz, setpoint_degc);
}

int ctrl_sched_op(ctrl_t *c, uint8_t op, uint8_t table, uint8_t count, uint16_t checksum,
                  bool follow_a, bool follow_b)
{
    switch (op) {
    case TSCHED_OP_COMMIT:
        return tsched_commit(&c->sched, &c->sched_cfg, table, count, checksum);
    case TSCHED_OP_ON:
        return tsched_on(&c->sched, follow_a, follow_b);
    case TSCHED_OP_OFF:
        tsched_off(&c->sched);
        return 0;
    case TSCHED_OP_CLEAR:
        tsched_clear(&c->sched);
        return 0;
    default:
        ctrl_inc(&c->sched.rejected);
        c->sched.last_error = TSCHED_E_OP;
        c->sched.rejected_flag = true;
        return tsched_errno(TSCHED_E_OP);
    }
}

void ctrl_sched_bad_frame(ctrl_t *c)
{
    tsched_bad_frame(&c->sched);
}

/* 3b: the schedule drives the set-points of the chambers that follow it. The phase comes
 * from the ramp generator (its state of the previous step): accelerating, or at rest with
 * a zero reference (the next motion is a ramp-up) -> ramp table; otherwise steady. */
static void apply_schedule(ctrl_t *c)
{
    const bool at_rest = c->ramp.out == 0.0f && c->ramp.acc == 0.0f;
    const bool ramp_phase = c->ramp.acc > 0.0f || at_rest;
    const bool on = tsched_step(&c->sched, &c->sched_cfg, c->speed_hz, ramp_phase);
    for (int i = 0; i < CTRL_N_CHAMBERS; ++i) {
        /* a scheduled chamber moves by the fast rule (the planner plans around its real
         * speed); a host set-point, or scheduling off, gives the normal shaping back */
        chamber_set_fast(&c->ch[i], on && c->sched.follow[i]);
    }
    if (!on) {
        return;
    }
    const float sp = c->sched.setpoint_degc;
    for (int i = 0; i < CTRL_N_CHAMBERS; ++i) {
        if (c->sched.follow[i] && (c->ch[i].target_degc != sp || !c->ch[i].enabled)) {
            if (chamber_set(&c->ch[i], &c->cal.chamber, true, sp) != 0) {
                ctrl_inc(&c->cmd_rejected); /* not reachable: tables are range-checked */
            }
        }
    }
}

static float motor_ff(const ctrl_calib_t *k, float ref_hz, float acc_hz_s)
{
    const float w = TWO_PI * ref_hz;
    const float wdot = TWO_PI * acc_hz_s;
    const float aw = w < 0.0f ? -w : w;
    const float torque = k->motor_J_kg_m2 * wdot + k->motor_b_N_m_s * w +
                         k->motor_Tc_N_m * w / (aw + k->motor_w0_rad_s);
    return k->motor_ke_V_s_rad * w + k->motor_R_ohm / k->motor_kt_N_m_A * torque;
}

/* motor_guard / heater_guard cause bits -> fault bits */
static uint32_t guard_faults(uint32_t m, uint32_t h)
{
    static const uint32_t MG[6] = {CTRL_F_FOLLOWING,   CTRL_F_SPEED_PLAUS, CTRL_F_OVERSPEED_EMF,
                                   CTRL_F_OVERCURRENT, CTRL_F_I2T,         CTRL_F_LOAD_TORQUE};
    static const uint32_t HG[6] = {CTRL_F_HEATER_A,       CTRL_F_HEATER_B,
                                   CTRL_F_HEATER_STUCK_A, CTRL_F_HEATER_STUCK_B,
                                   CTRL_F_CHAMBER_XCHECK, 0u};
    uint32_t f = 0u;
    for (unsigned i = 0; i < 6u; ++i) {
        f |= (m & (1u << i)) ? MG[i] : 0u;
        f |= (h & (1u << i)) ? HG[i] : 0u;
    }
    return f;
}

static uint32_t fault_causes(ctrl_t *c, const ctrl_inputs_t *in, float dt_s)
{
    const ctrl_calib_t *k = &c->cal;
    uint32_t f = guard_faults(c->mguard.causes, c->hguard.causes);
    if (in->estop) {
        f |= CTRL_F_ESTOP;
    }
    /* The host matters while the rotor is driven, and until its loss is cleared. */
    const uint8_t st = c->sup.state;
    if (in->host_lost && (st == CTRL_STATE_RUN || st == CTRL_STATE_HOLD || st == CTRL_STATE_STOP ||
                          (c->sup.faults & CTRL_F_HOST_LOST) != 0u)) {
        f |= CTRL_F_HOST_LOST;
    }
    if (in->cmd_rate_high) {
        f |= CTRL_F_CMD_RATE;
    }
    if (in->host_session_conflict) {
        f |= CTRL_F_HOST_SESSION;
    }
    if (c->sup.state != CTRL_STATE_BOOT) {
        if (!in->plant_alive) {
            f |= CTRL_F_PLANT_HB_LOST;
        }
        if (!in->sensors_fresh || !in->thermo_fresh) {
            f |= CTRL_F_SENSOR_STALE;
        }
    }
    const float as = c->speed_hz < 0.0f ? -c->speed_hz : c->speed_hz;
    if (as > k->overspeed_hz) {
        f |= CTRL_F_OVERSPEED;
    }
    if (c->ch[0].have_meas && c->ch[0].meas_degc > k->overtemp_degc) {
        f |= CTRL_F_OVERTEMP_A;
    }
    if (c->ch[1].have_meas && c->ch[1].meas_degc > k->overtemp_degc) {
        f |= CTRL_F_OVERTEMP_B;
    }
    if (c->ch[0].tc_fault) {
        f |= CTRL_F_TC_A;
    }
    if (c->ch[1].tc_fault) {
        f |= CTRL_F_TC_B;
    }
    if (c->vib.amp_alpha_rad > k->vib_limit_rad || c->vib.amp_beta_rad > k->vib_limit_rad) {
        f |= CTRL_F_VIBRATION;
    }
    if (in->plant_contact) {
        f |= CTRL_F_CONTACT;
    }
    f |= (c->sguard.causes & SENSOR_GUARD_C_PROBE) ? CTRL_F_PROBE_PLAUS : 0u;
    f |= (c->sguard.causes & SENSOR_GUARD_C_ACCEL) ? CTRL_F_ACCEL_PLAUS : 0u;
    /* The rotor's centre (the last revolution's mean probe readings) follows the housing.
     * Chamber A holds the +X and +Y springs, B the -X and -Y ones: a temperature difference
     * between them (the SMA springs' force grows with temperature) moves the housing along
     * the diagonal, which the probes see in the ratio centre_thermal_ratio (X / Y). A broken
     * spring moves it along one axis: off that line. */
    const float off_rad = c->vib.mean_alpha_rad - k->centre_thermal_ratio * c->vib.mean_beta_rad;
    const float lim_rad = k->centre_limit_m / k->vib.probe_height_m;
    if (off_rad > lim_rad || off_rad < -lim_rad) {
        f |= CTRL_F_HOUSING;
    }
    /* CAN errors: leaky bucket over the growth of the monotonic rx error total */
    const uint32_t d = in->rx_errors - c->last_rx_errors;
    c->last_rx_errors = in->rx_errors;
    c->can_bucket += (float)d - k->can_err_leak_1_s * dt_s;
    c->can_bucket = ctrl_clampf(c->can_bucket, 0.0f, 2.0f * k->can_err_limit);
    if (in->bus_off || c->can_bucket >= k->can_err_limit) {
        f |= CTRL_F_CAN_ERRORS;
    }
    if (c->probe_bad_run >= k->nonfinite_limit) {
        f |= CTRL_F_INPUT_INVALID;
    }
    /* board timing: leaky bucket over the growth of the monotonic missed-period count */
    const uint32_t o = in->overruns - c->last_overruns;
    c->last_overruns = in->overruns;
    c->overrun_bucket += (float)o - k->overrun_leak_1_s * dt_s;
    c->overrun_bucket = ctrl_clampf(c->overrun_bucket, 0.0f, 2.0f * k->overrun_limit);
    if (c->overrun_bucket >= k->overrun_limit) {
        f |= CTRL_F_OVERRUN;
    }
    return f;
}

void ctrl_step(ctrl_t *c, const ctrl_inputs_t *in, float dt_s, ctrl_outputs_t *out)
{
    if (!ctrl_finite(dt_s) || dt_s <= 0.0f || dt_s > 1.0f) {
        ctrl_inc(&c->bad_dt);
        *out = c->out;
        return;
    }
    const ctrl_calib_t *k = &c->cal;
    ctrl_inc(&c->steps);
    c->uptime_us += (uint32_t)(dt_s * 1.0e6f + 0.5f); /* dt_s <= 1 s: fits 32 bits */

    /* 1-2: sensors */
    speed_est_update(&c->est, &k->est, in->encoder_count, in->enc_new, dt_s);
    c->speed_hz = speed_est_hz(&c->est, &k->est);
    c->vib_dt_s += dt_s;
    if (in->enc_new) {
        if (ctrl_finite(in->probe_x_m) && ctrl_finite(in->probe_y_m)) {
            c->probe_bad_run = 0u;
        } else {
            ++c->probe_bad_run;
        }
        vibmon_update(&c->vib, &k->vib, in->encoder_count, in->probe_x_m, in->probe_y_m,
                      c->vib_dt_s);
        c->vib_dt_s = 0.0f;
    }
    /* 2a: sensor plausibility */
    const sensor_guard_in_t sgi = {.probe_m = {in->probe_x_m, in->probe_y_m},
                                   .probe_new = in->enc_new,
                                   .accel_m_s2 = {in->accel_x_m_s2, in->accel_y_m_s2},
                                   .accel_new = in->accel_new,
                                   .speed_hz = c->speed_hz};
    (void)sensor_guard_step(&c->sguard, &c->sguard_cfg, &sgi, dt_s);
    /* 2b: motor guard, on the period the last output drove */
    const motor_guard_in_t mgi = {.current_A = in->motor_current_A,
                                  .current_new = in->current_new,
                                  .v_prev_V = c->out.motor_voltage_V,
                                  .drive_prev = c->out.drive_enable,
                                  .speed_hz = c->speed_hz,
                                  .ref_hz = c->ramp.out,
                                  .limited = c->speed_pi.saturated};
    (void)motor_guard_step(&c->mguard, &c->mguard_cfg, &mgi, dt_s);

    /* 3: commands */
    uint8_t req = take_command(c, in);
    if (in->sp_new) {
        tsched_off(&c->sched); /* a host set-point takes the chambers back */
    }
    take_setpoints(c, in);
    apply_schedule(c);

    /* 4: chambers on each new thermocouple sample (state from the previous step; FAULT
     * below overrides the duty in this same step) */
    c->tc_dt_s += dt_s;
    if (in->tc_new) {
        /* 4a: heater guard, on the power applied since the last sample */
        heater_guard_in_t hgi;
        for (int i = 0; i < CTRL_N_CHAMBERS; ++i) {
            hgi.meas_degc[i] = in->tc_degc[i];
            hgi.valid[i] = c->ch[i].have_meas && !c->ch[i].tc_fault && !in->tc_flag[i];
            hgi.power_W[i] =
                c->out.heater_enable[i] ? c->out.heater_duty[i] * k->chamber.heater_max_W : 0.0f;
        }
        (void)heater_guard_step(&c->hguard, &c->hguard_cfg, &hgi, c->tc_dt_s);
        const uint8_t st = c->sup.state;
        const bool heat = st == CTRL_STATE_IDLE || st == CTRL_STATE_RUN || st == CTRL_STATE_HOLD;
        for (int i = 0; i < CTRL_N_CHAMBERS; ++i) {
            c->out.heater_duty[i] = chamber_step(&c->ch[i], &k->chamber, in->tc_degc[i],
                                                 in->tc_flag[i], heat, c->tc_dt_s);
        }
        c->tc_dt_s = 0.0f;
    }

    /* 5: supervisor */
    c->causes = fault_causes(c, in, dt_s);
    const bool ready_now = in->plant_alive && in->sensors_fresh && in->thermo_fresh &&
                           c->est.init && c->ch[0].have_meas && c->ch[1].have_meas;
    c->boot_s = ready_now ? c->boot_s + dt_s : 0.0f;
    const float as = c->speed_hz < 0.0f ? -c->speed_hz : c->speed_hz;
    const supervisor_in_t si = {
        .causes = c->causes,
        .ready = ready_now && c->boot_s >= k->boot_min_s,
        .stopped = c->ramp.out == 0.0f && as < k->stopped_hz,
        .request = req,
    };
    const uint8_t prev = c->sup.state;
    const uint8_t st = supervisor_step(&c->sup, &si, k->fault_mask);
    if (st == CTRL_STATE_FAULT) {
        tsched_off(&c->sched);
    }

    /* 6: outputs */
    if (st == CTRL_STATE_RUN || st == CTRL_STATE_HOLD || st == CTRL_STATE_STOP) {
        if (prev != CTRL_STATE_RUN && prev != CTRL_STATE_HOLD && prev != CTRL_STATE_STOP) {
            ramp_reset(&c->ramp, c->speed_hz); /* start from where the shaft is */
            pi_reset(&c->speed_pi, 0.0f, 0.0f);
        }
        c->ramp.hold = st == CTRL_STATE_HOLD;
        if (st == CTRL_STATE_STOP) {
            const bool lost = (c->sup.faults & CTRL_F_RAMP_STOP) != 0u;
            (void)ramp_set(&c->ramp, 0.0f, lost ? k->host_lost_stop_rate_hz_s : k->stop_rate_hz_s);
        } else {
            (void)ramp_set(&c->ramp, c->target_hz, c->ramp_hz_s);
        }
        (void)ramp_step(&c->ramp, dt_s);
        const float ff = motor_ff(k, c->ramp.out, c->ramp.acc);
        /* the firmware current limit: a voltage window around the back-EMF estimate */
        float v_lo, v_hi;
        motor_guard_v_window(&c->mguard, &c->mguard_cfg, c->speed_hz, &v_lo, &v_hi);
        const pi_cfg_t pc = {.kp = k->speed_kp_V_Hz,
                             .ki = k->speed_ki_V_Hz_s,
                             .out_min = ctrl_clampf(v_lo, -k->v_max_V, k->v_max_V),
                             .out_max = ctrl_clampf(v_hi, -k->v_max_V, k->v_max_V)};
        const float v = pi_update(&c->speed_pi, &pc, c->ramp.out - c->speed_hz, ff, dt_s);
        if (ctrl_finite(v)) {
            c->out.motor_voltage_V = v;
            c->motor_ff_V = ff;
        } else {
            ctrl_inc(&c->nonfinite_out);
        }
        c->out.drive_enable = true;
    } else {
        ramp_reset(&c->ramp, 0.0f);
        pi_reset(&c->speed_pi, 0.0f, 0.0f);
        c->out.motor_voltage_V = 0.0f;
        c->out.drive_enable = false;
        c->motor_ff_V = 0.0f;
    }
    if (st == CTRL_STATE_FAULT || st == CTRL_STATE_BOOT || st == CTRL_STATE_STOP) {
        c->out.heater_duty[0] = 0.0f;
        c->out.heater_duty[1] = 0.0f;
    }
    const bool heat_state = st == CTRL_STATE_IDLE || st == CTRL_STATE_RUN || st == CTRL_STATE_HOLD;
    for (int i = 0; i < CTRL_N_CHAMBERS; ++i) {
        c->out.heater_enable[i] = heat_state && c->ch[i].enabled;
    }
    *out = c->out;
}
