/* The controller as one step function of plain arrays: see rig_flat.h. */
#include "rig_flat.h"

#include <errno.h>
#include <math.h>
#include <stdbool.h>
#include <string.h>

#include "ctrl_util.h"

#define MAGIC 0x52464C54u /* "RFLT" */

typedef struct {
    uint32_t magic;
    ctrl_t ctrl;
    ctrl_inputs_t in;
    float cmd_seq, sp_seq, sched_seq; /* last seen */
    float params[RIG_FLAT_N_PARAMS];  /* last given */
    uint32_t params_u32[RIG_FLAT_N_PARAMS_U32];
    uint32_t param_rejected;
    bool param_ok;
    uint8_t sched_error; /* TSCHED_E_* of the last transfer's first failure */
} flat_t;

_Static_assert(sizeof(flat_t) <= RIG_FLAT_STATE_WORDS * sizeof(uint32_t),
               "RIG_FLAT_STATE_WORDS too small for the controller state");
_Static_assert(_Alignof(flat_t) <= 8, "the state needs more than 8-byte alignment");

typedef struct {
    size_t offset;
    const char *name;
} param_t;

#define P(index, field, unit)                                                                      \
    [RIG_FLAT_PARAM_##index] = {offsetof(ctrl_calib_t, field), #field " " unit}
static const param_t PARAMS[RIG_FLAT_N_PARAMS] = {
    P(EST_COUNTS_PER_REV, est.counts_per_rev, "[counts/rev]"),
    P(EST_POLE_RAD_S, est.pole_rad_s, "[rad/s]"),
    P(EST_RESYNC_COUNTS, est.resync_counts, "[counts]"),
    P(VIB_PROBE_HEIGHT_M, vib.probe_height_m, "[m]"),
    P(VIB_COUNTS_PER_REV, vib.counts_per_rev, "[counts/rev]"),
    P(VIB_WINDOW_TIMEOUT_S, vib.window_timeout_s, "[s]"),
    P(CH_KP_W_K, chamber.kp_W_K, "[W/K]"),
    P(CH_KI_W_K_S, chamber.ki_W_K_s, "[W/(K s)]"),
    P(CH_HEATER_MAX_W, chamber.heater_max_W, "[W]"),
    P(CH_MODEL_C_J_K, chamber.model_C_J_K, "[J/K]"),
    P(CH_MODEL_G_W_K, chamber.model_G_W_K, "[W/K]"),
    P(CH_AMBIENT_DEGC, chamber.ambient_degc, "[degC]"),
    P(CH_REF_TAU_S, chamber.ref_tau_s, "[s]"),
    P(CH_REF_RATE_UP, chamber.ref_rate_up, "[K/s]"),
    P(CH_REF_RATE_DN, chamber.ref_rate_dn, "[K/s]"),
    P(CH_MEAS_LAG_S, chamber.meas_lag_s, "[s]"),
    P(CH_FAST_TAU_S, chamber.fast_tau_s, "[s]"),
    P(CH_FAST_HEADROOM_UP, chamber.fast_headroom_up, "[-]"),
    P(CH_FAST_HEADROOM_DN, chamber.fast_headroom_dn, "[-]"),
    P(CH_TREF_MIN_DEGC, chamber.tref_min_degc, "[degC]"),
    P(CH_TREF_MAX_DEGC, chamber.tref_max_degc, "[degC]"),
    P(CH_TC_MIN_DEGC, chamber.tc_min_degc, "[degC]"),
    P(CH_TC_MAX_DEGC, chamber.tc_max_degc, "[degC]"),
    P(CH_TC_FROZEN_S, chamber.tc_frozen_s, "[s]"),
    P(SPEED_KP_V_HZ, speed_kp_V_Hz, "[V/Hz]"),
    P(SPEED_KI_V_HZ_S, speed_ki_V_Hz_s, "[V/(Hz s)]"),
    P(V_MAX_V, v_max_V, "[V]"),
    P(MOTOR_R_OHM, motor_R_ohm, "[ohm]"),
    P(MOTOR_KT_N_M_A, motor_kt_N_m_A, "[N m/A]"),
    P(MOTOR_KE_V_S_RAD, motor_ke_V_s_rad, "[V s/rad]"),
    P(MOTOR_J_KG_M2, motor_J_kg_m2, "[kg m^2]"),
    P(MOTOR_B_N_M_S, motor_b_N_m_s, "[N m s/rad]"),
    P(MOTOR_TC_N_M, motor_Tc_N_m, "[N m]"),
    P(MOTOR_W0_RAD_S, motor_w0_rad_s, "[rad/s]"),
    P(MAX_TARGET_HZ, max_target_hz, "[Hz]"),
    P(MAX_RAMP_HZ_S, max_ramp_hz_s, "[Hz/s]"),
    P(STOP_RATE_HZ_S, stop_rate_hz_s, "[Hz/s]"),
    P(STOPPED_HZ, stopped_hz, "[Hz]"),
    P(OVERSPEED_HZ, overspeed_hz, "[Hz]"),
    P(OVERTEMP_DEGC, overtemp_degc, "[degC]"),
    P(VIB_LIMIT_RAD, vib_limit_rad, "[rad]"),
    P(CAN_ERR_LIMIT, can_err_limit, "[errors]"),
    P(CAN_ERR_LEAK_1_S, can_err_leak_1_s, "[errors/s]"),
    P(BOOT_MIN_S, boot_min_s, "[s]"),
    P(SCHED_SPEED_MAX_HZ, sched_speed_max_hz, "[Hz]"),
    P(SCHED_HYST_HZ, sched_hyst_hz, "[Hz]"),
};
#undef P

#define U(index, field, unit)                                                                      \
    [RIG_FLAT_PARAMU_##index] = {offsetof(ctrl_calib_t, field), #field " " unit}
static const param_t PARAMS_U32[RIG_FLAT_N_PARAMS_U32] = {
    U(CH_TC_BAD_LIMIT, chamber.tc_bad_limit, "[samples]"),
    U(NONFINITE_LIMIT, nonfinite_limit, "[steps]"),
    U(FAULT_MASK, fault_mask, "[-]"),
};
#undef U

static float *pf(ctrl_calib_t *cal, size_t i)
{
    return (float *)(void *)((unsigned char *)cal + PARAMS[i].offset);
}

static uint32_t *pu(ctrl_calib_t *cal, size_t i)
{
    return (uint32_t *)(void *)((unsigned char *)cal + PARAMS_U32[i].offset);
}

static void to_arrays(ctrl_calib_t *cal, float *params, uint32_t *params_u32)
{
    for (size_t i = 0; i < RIG_FLAT_N_PARAMS; ++i) {
        params[i] = *pf(cal, i);
    }
    for (size_t i = 0; i < RIG_FLAT_N_PARAMS_U32; ++i) {
        params_u32[i] = *pu(cal, i);
    }
}

/* the fields of the arrays into *cal (a NULL array leaves its fields as they are) */
static void from_arrays(ctrl_calib_t *cal, const float *params, const uint32_t *params_u32)
{
    for (size_t i = 0; params != NULL && i < RIG_FLAT_N_PARAMS; ++i) {
        *pf(cal, i) = params[i];
    }
    for (size_t i = 0; params_u32 != NULL && i < RIG_FLAT_N_PARAMS_U32; ++i) {
        *pu(cal, i) = params_u32[i];
    }
}

void rig_flat_default_params(float params[RIG_FLAT_N_PARAMS],
                             uint32_t params_u32[RIG_FLAT_N_PARAMS_U32])
{
    ctrl_calib_t cal;
    ctrl_calib_default(&cal);
    to_arrays(&cal, params, params_u32);
}

const char *rig_flat_param_name(size_t i)
{
    if (i < RIG_FLAT_N_PARAMS) {
        return PARAMS[i].name;
    }
    if (i - RIG_FLAT_N_PARAMS < RIG_FLAT_N_PARAMS_U32) {
        return PARAMS_U32[i - RIG_FLAT_N_PARAMS].name;
    }
    return NULL;
}

static flat_t *flat(uint32_t *state)
{
    if (state == NULL || ((uintptr_t)state & 7u) != 0u) {
        return NULL;
    }
    return (flat_t *)(void *)state;
}

int rig_flat_init(uint32_t state[RIG_FLAT_STATE_WORDS], const float params[RIG_FLAT_N_PARAMS],
                  const uint32_t params_u32[RIG_FLAT_N_PARAMS_U32])
{
    flat_t *f = flat(state);
    if (f == NULL) {
        return -EINVAL;
    }
    memset(f, 0, sizeof *f);
    ctrl_calib_t cal;
    ctrl_calib_default(&cal);
    from_arrays(&cal, params, params_u32);
    const int rc = ctrl_init(&f->ctrl, &cal);
    to_arrays(&f->ctrl.cal, f->params, f->params_u32);
    f->param_ok = rc == 0;
    f->param_rejected = rc == 0 ? 0u : 1u;
    f->magic = MAGIC;
    return rc == 0 ? 0 : -EINVAL;
}

/* A sequence number that changed (a non-finite one never counts as a change). */
static bool changed(float seq, float *last)
{
    if (!ctrl_finite(seq) || seq == *last) {
        return false;
    }
    *last = seq;
    return true;
}

static bool flag(float v)
{
    return v == 1.0f;
}

/* A small non-negative whole number, or `bad` for anything else. */
static uint8_t small(float v, uint8_t bad)
{
    return (v >= 0.0f && v <= 255.0f && floorf(v) == v) ? (uint8_t)v : bad;
}

/* The wire's resolution, as tsched_commit quantises (0 when out of range: the commit is then
 * refused for the range before the checksum is looked at). */
static uint16_t wire(float v, float per_unit)
{
    const float q = floorf(v * per_unit + 0.5f);
    return (ctrl_finite(q) && q >= 0.0f && q <= 65535.0f) ? (uint16_t)q : 0u;
}

/* keep the first failure's reason (TSCHED_E_*: the call returns an errno value, the schedule
 * keeps the reason in last_error) */
static void note(const ctrl_t *c, int rc, int *first)
{
    if (rc != 0 && *first == 0) {
        *first = c->sched.last_error;
    }
}

/* Clear, transfer the tables with entries, ON or OFF; returns the first TSCHED_E_* or 0. */
static uint8_t schedule_transfer(ctrl_t *c, const float *s)
{
    int first = 0;
    note(c, ctrl_sched_op(c, TSCHED_OP_CLEAR, 0u, 0u, 0u, false, false), &first);
    static const uint8_t tables[2] = {TSCHED_RAMP, TSCHED_STEADY};
    static const int count_at[2] = {RIG_FLAT_SCHED_RAMP_COUNT, RIG_FLAT_SCHED_STEADY_COUNT};
    static const int hz_at[2] = {RIG_FLAT_SCHED_RAMP_HZ, RIG_FLAT_SCHED_STEADY_HZ};
    static const int degc_at[2] = {RIG_FLAT_SCHED_RAMP_DEGC, RIG_FLAT_SCHED_STEADY_DEGC};
    for (int t = 0; t < 2; ++t) {
        const uint8_t count = small(s[count_at[t]], 255u);
        if (count == 0u) {
            continue;
        }
        uint16_t mhz[RIG_FLAT_SCHED_ENTRIES];
        uint16_t cdeg[RIG_FLAT_SCHED_ENTRIES];
        const uint8_t n = count <= RIG_FLAT_SCHED_ENTRIES ? count : 1u;
        bool ok = true;
        for (uint8_t i = 0; i < n && ok; ++i) {
            const float hz = s[hz_at[t] + i];
            const float degc = s[degc_at[t] + i];
            const int rc = ctrl_sched_entry(c, tables[t], i, count, hz, degc);
            note(c, rc, &first);
            ok = rc == 0;
            mhz[i] = wire(hz, 1000.0f);
            cdeg[i] = wire(degc, 100.0f);
        }
        if (ok) {
            const uint16_t crc = tsched_checksum(tables[t], count, mhz, cdeg);
            note(c, ctrl_sched_op(c, TSCHED_OP_COMMIT, tables[t], count, crc, false, false),
                 &first);
        }
    }
    if (flag(s[RIG_FLAT_SCHED_ON])) {
        note(c,
             ctrl_sched_op(c, TSCHED_OP_ON, 0u, 0u, 0u, flag(s[RIG_FLAT_SCHED_FOLLOW_A]),
                           flag(s[RIG_FLAT_SCHED_FOLLOW_B])),
             &first);
    } else {
        note(c, ctrl_sched_op(c, TSCHED_OP_OFF, 0u, 0u, 0u, false, false), &first);
    }
    return (uint8_t)first;
}

static void calibration(flat_t *f, const float *params, const uint32_t *params_u32)
{
    const bool new_f = params != NULL && memcmp(params, f->params, sizeof f->params) != 0;
    const bool new_u =
        params_u32 != NULL && memcmp(params_u32, f->params_u32, sizeof f->params_u32) != 0;
    if (!new_f && !new_u) {
        return;
    }
    if (new_f) {
        memcpy(f->params, params, sizeof f->params);
    }
    if (new_u) {
        memcpy(f->params_u32, params_u32, sizeof f->params_u32);
    }
    ctrl_calib_t cal = f->ctrl.cal; /* fields without an index stay */
    from_arrays(&cal, f->params, f->params_u32);
    f->param_ok = ctrl_set_calib(&f->ctrl, &cal) == 0;
    if (!f->param_ok) {
        ctrl_inc(&f->param_rejected);
    }
}

void rig_flat_step(uint32_t state[RIG_FLAT_STATE_WORDS], uint32_t encoder_count,
                   const float sensors[RIG_FLAT_N_SENSORS], const uint8_t flags[RIG_FLAT_N_FLAGS],
                   const float command[RIG_FLAT_N_COMMAND],
                   const float schedule[RIG_FLAT_N_SCHEDULE], const float params[RIG_FLAT_N_PARAMS],
                   const uint32_t params_u32[RIG_FLAT_N_PARAMS_U32], float dt_s,
                   float out[RIG_FLAT_N_OUT], uint32_t status[RIG_FLAT_N_STATUS])
{
    flat_t *f = flat(state);
    if (f == NULL || f->magic != MAGIC) {
        memset(out, 0, RIG_FLAT_N_OUT * sizeof out[0]);
        memset(status, 0, RIG_FLAT_N_STATUS * sizeof status[0]);
        status[RIG_FLAT_STATUS_STATE] = RIG_FLAT_NOT_INITIALISED;
        return;
    }
    ctrl_t *c = &f->ctrl;
    ctrl_inputs_t *in = &f->in;
    calibration(f, params, params_u32);

    in->encoder_count = encoder_count;
    in->probe_x_m = sensors[RIG_FLAT_SENSOR_PROBE_X_M];
    in->probe_y_m = sensors[RIG_FLAT_SENSOR_PROBE_Y_M];
    in->accel_x_m_s2 = sensors[RIG_FLAT_SENSOR_ACCEL_X_M_S2];
    in->accel_y_m_s2 = sensors[RIG_FLAT_SENSOR_ACCEL_Y_M_S2];
    in->tc_degc[0] = sensors[RIG_FLAT_SENSOR_TC_A_DEGC];
    in->tc_degc[1] = sensors[RIG_FLAT_SENSOR_TC_B_DEGC];
    in->enc_new = flags[RIG_FLAT_FLAG_ENC_NEW] != 0u;
    in->accel_new = flags[RIG_FLAT_FLAG_ACCEL_NEW] != 0u;
    in->tc_new = flags[RIG_FLAT_FLAG_TC_NEW] != 0u;
    in->tc_flag[0] = flags[RIG_FLAT_FLAG_TC_BAD_A] != 0u;
    in->tc_flag[1] = flags[RIG_FLAT_FLAG_TC_BAD_B] != 0u;
    in->estop = flags[RIG_FLAT_FLAG_ESTOP] != 0u;
    in->sensors_fresh = flags[RIG_FLAT_FLAG_SENSORS_FRESH] != 0u;
    in->thermo_fresh = flags[RIG_FLAT_FLAG_THERMO_FRESH] != 0u;
    in->plant_alive = flags[RIG_FLAT_FLAG_PLANT_ALIVE] != 0u;
    in->plant_contact = flags[RIG_FLAT_FLAG_CONTACT] != 0u;

    in->cmd_new = changed(command[RIG_FLAT_CMD_SEQ], &f->cmd_seq);
    if (in->cmd_new) {
        in->cmd_request = small(command[RIG_FLAT_CMD_REQUEST], 255u);
        in->cmd_target_hz = command[RIG_FLAT_CMD_TARGET_HZ];
        in->cmd_ramp_hz_s = command[RIG_FLAT_CMD_RAMP_HZ_S];
    }
    in->sp_new = changed(command[RIG_FLAT_CMD_SP_SEQ], &f->sp_seq);
    if (in->sp_new) {
        in->sp_enable[0] = flag(command[RIG_FLAT_CMD_SP_ENABLE_A]);
        in->sp_enable[1] = flag(command[RIG_FLAT_CMD_SP_ENABLE_B]);
        in->sp_tref_degc[0] = command[RIG_FLAT_CMD_SP_TREF_A_DEGC];
        in->sp_tref_degc[1] = command[RIG_FLAT_CMD_SP_TREF_B_DEGC];
    }
    if (changed(schedule[RIG_FLAT_SCHED_SEQ], &f->sched_seq)) {
        f->sched_error = schedule_transfer(c, schedule);
    }

    ctrl_outputs_t o;
    ctrl_step(c, in, dt_s, &o);
    in->cmd_new = false;
    in->sp_new = false;

    out[RIG_FLAT_OUT_MOTOR_V] = o.drive_enable ? o.motor_voltage_V : 0.0f;
    out[RIG_FLAT_OUT_DRIVE_ENABLE] = o.drive_enable ? 1.0f : 0.0f;
    out[RIG_FLAT_OUT_HEATER_A] = o.heater_duty[0];
    out[RIG_FLAT_OUT_HEATER_B] = o.heater_duty[1];
    out[RIG_FLAT_OUT_SPEED_EST_HZ] = c->speed_hz;
    out[RIG_FLAT_OUT_TARGET_HZ] = c->target_hz;
    out[RIG_FLAT_OUT_VIB_ALPHA_RAD] = c->vib.amp_alpha_rad;
    out[RIG_FLAT_OUT_VIB_BETA_RAD] = c->vib.amp_beta_rad;
    out[RIG_FLAT_OUT_TSET_A_DEGC] = c->ch[0].target_degc;
    out[RIG_FLAT_OUT_TSET_B_DEGC] = c->ch[1].target_degc;
    out[RIG_FLAT_OUT_SCHED_SETPOINT_DEGC] = c->sched.setpoint_degc;
    for (int i = 0; i < RIG_FLAT_N_OUT; ++i) {
        if (!ctrl_finite(out[i])) {
            out[i] = 0.0f; /* never a NaN as a number (the core's values are finite anyway) */
        }
    }
    status[RIG_FLAT_STATUS_STATE] = c->sup.state;
    status[RIG_FLAT_STATUS_FAULTS] = c->sup.faults;
    status[RIG_FLAT_STATUS_WARNINGS] = c->sup.warnings;
    status[RIG_FLAT_STATUS_CAUSES] = c->causes;
    status[RIG_FLAT_STATUS_CMD_REJECTED] = c->cmd_rejected;
    status[RIG_FLAT_STATUS_PARAM_OK] = f->param_ok ? 1u : 0u;
    status[RIG_FLAT_STATUS_PARAM_REJECTED] = f->param_rejected;
    status[RIG_FLAT_STATUS_SCHED_ON] = c->sched.on ? 1u : 0u;
    status[RIG_FLAT_STATUS_SCHED_ERROR] = f->sched_error;
    status[RIG_FLAT_STATUS_STEPS] = c->steps;
}
