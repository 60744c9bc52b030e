#include "rig_node.h"

enum {
    RX_ENC,
    RX_ACCEL,
    RX_THERMO,
    RX_STATUS,
    RX_ESTOP,
    RX_CMD,
    RX_SETPOINT,
    RX_SCHED_ENTRY,
    RX_SCHED_COMMIT,
    RX_HEARTBEAT,
    RX_N
};
_Static_assert(RX_N == RIG_NODE_N_RX, "receive table size");

/* The host's event channels: strict counter rule, resynchronised by a new host session. */
static const uint8_t host_channels[] = {RX_ESTOP, RX_CMD, RX_SETPOINT, RX_SCHED_ENTRY,
                                        RX_SCHED_COMMIT};

const rig_e2e_rx_spec_t rig_node_rx_spec[RX_N] = {
    [RX_ENC] = {RIG_ID_PLANT_ENC_PROBE, RIG_NODE_SENSOR_TMO_US},
    [RX_ACCEL] = {RIG_ID_PLANT_ACCEL, RIG_NODE_SENSOR_TMO_US},
    [RX_THERMO] = {RIG_ID_PLANT_THERMO, RIG_NODE_THERMO_TMO_US},
    [RX_STATUS] = {RIG_ID_PLANT_STATUS, RIG_NODE_HB_TMO_US},
    [RX_ESTOP] = {RIG_ID_HOST_ESTOP, 0u},
    [RX_CMD] = {RIG_ID_HOST_CMD, 0u},
    [RX_SETPOINT] = {RIG_ID_HOST_SETPOINT, 0u},
    [RX_SCHED_ENTRY] = {RIG_ID_HOST_SCHED_ENTRY, 0u},
    [RX_SCHED_COMMIT] = {RIG_ID_HOST_SCHED_COMMIT, 0u},
    [RX_HEARTBEAT] = {RIG_ID_HOST_HEARTBEAT, 0u}, /* the node times it: host clock */
};
const size_t rig_node_rx_spec_len = RX_N;

static void inc(uint32_t *c)
{
    if (*c != UINT32_MAX) {
        ++*c;
    }
}

int rig_node_init(rig_node_t *n, const ctrl_calib_t *cal, const rig_node_io_t *io, bool lockstep)
{
    *n = (rig_node_t){0};
    int rc = ctrl_init(&n->ctrl, cal);
    _Static_assert(sizeof n->spec / sizeof n->spec[0] == RX_N, "receive table size");
    for (size_t i = 0; i < RX_N; ++i) {
        n->spec[i] = rig_node_rx_spec[i];
    }
    if (rig_e2e_rx_init(&n->rx, n->spec, RX_N) != 0) {
        rc = -RIG_EINVAL;
    }
    for (size_t i = 0; i < sizeof host_channels; ++i) {
        rig_e2e_rx_set_strict(&n->rx, host_channels[i]);
    }
    n->cmd_tokens = n->ctrl.cal.host_cmd_burst;
    if (io == NULL || io->tx == NULL) {
        return -RIG_EINVAL;
    }
    n->io = *io;
    n->lockstep = lockstep;
    return rc;
}

static int decode_failed(rig_node_t *n)
{
    inc(&n->decode_errors);
    return RIG_NODE_ERR_DECODE;
}

/* A frame that must win whatever the counters hold: STOP or an asserted e-stop. Decoded
 * before the E2E check, which rig_e2e_rx_accept_any still applies (ID, DLC, CRC). */
static bool is_stop_frame(uint32_t can_id, const uint8_t *data, size_t dlc)
{
    if (data == NULL || dlc != RIG_E2E_DLC) {
        return false;
    }
    if (can_id == RIG_ID_HOST_CMD) {
        rig_host_cmd_t m;
        return rig_unpack_host_cmd(data, &m) == 0 && m.request == CTRL_REQ_STOP;
    }
    if (can_id == RIG_ID_HOST_ESTOP) {
        rig_estop_t m;
        return rig_unpack_estop(data, &m) == 0 && m.estop;
    }
    return false;
}

/* The host's time: the board's host clock if it set one, else the node's clock. */
static uint32_t host_time(const rig_node_t *n, uint32_t now_us)
{
    return n->host_clock_set ? n->host_now_us : now_us;
}

/* Token bucket of the non-stop host frames: true when this frame may pass. */
static bool rate_ok(rig_node_t *n, uint32_t now_us)
{
    const ctrl_calib_t *k = &n->ctrl.cal;
    const uint32_t dt_us = now_us - n->cmd_tokens_us;
    n->cmd_tokens_us = now_us;
    /* beyond 1 s the bucket is full anyway (and the float product stays exact enough) */
    const float dt_s = dt_us >= 1000000u ? 1.0f : (float)dt_us * 1.0e-6f;
    n->cmd_tokens += k->host_cmd_rate_hz * dt_s;
    if (n->cmd_tokens > k->host_cmd_burst) {
        n->cmd_tokens = k->host_cmd_burst;
    }
    if (n->cmd_tokens < 1.0f) {
        inc(&n->cmd_rate_dropped);
        n->in.cmd_rate_high = true;
        return false;
    }
    n->cmd_tokens -= 1.0f;
    return true;
}

int rig_node_rx(rig_node_t *n, uint32_t can_id, const uint8_t *data, size_t dlc, uint32_t now_us)
{
    const bool stop = is_stop_frame(can_id, data, dlc);
    const int ch = stop ? rig_e2e_rx_accept_any(&n->rx, can_id, data, dlc, now_us)
                        : rig_e2e_rx_accept(&n->rx, can_id, data, dlc, now_us);
    if (ch < 0) {
        return ch;
    }
    if (!stop && ch != RX_HEARTBEAT && ch != RX_ESTOP) {
        for (size_t i = 0; i < sizeof host_channels; ++i) {
            if (host_channels[i] == ch && !rate_ok(n, now_us)) {
                return RIG_NODE_ERR_RATE;
            }
        }
    }
    ctrl_inputs_t *in = &n->in;
    switch (ch) {
    case RX_ENC: {
        rig_enc_probe_t m;
        if (rig_unpack_enc_probe(data, &m) != 0) {
            return decode_failed(n);
        }
        n->enc32 = n->enc_have ? rig_enc_extend(n->enc32, m.encoder_low) : m.encoder_low;
        n->enc_have = true;
        in->encoder_count = n->enc32;
        in->probe_x_m = m.probe_x_m;
        in->probe_y_m = m.probe_y_m;
        in->enc_new = true;
        if (n->tick_have) {
            const int32_t d = rig_tick_diff(m.tick, n->tick);
            n->tick_ext += (uint32_t)d;
            /* schedule phase = extended tick mod 100, so no beat is lost at the 16-bit wrap */
            n->tick_phase = (uint8_t)(((int32_t)n->tick_phase + d % 100 + 100) % 100);
        } else {
            n->tick_ext = m.tick;
            n->tick_phase = (uint8_t)(m.tick % 100u);
        }
        n->tick = m.tick;
        n->tick_have = true;
        if ((n->accel_tick & 0xFFu) != (m.tick & 0xFFu)) { /* the accel frame has 8 bits */
            inc(&n->tick_mismatch);
        }
        return RIG_NODE_TICK;
    }
    case RX_ACCEL: {
        rig_accel_t m;
        if (rig_unpack_accel(data, &m) != 0) {
            return decode_failed(n);
        }
        in->accel_x_m_s2 = m.accel_x_m_s2;
        in->accel_y_m_s2 = m.accel_y_m_s2;
        in->accel_new = true;
        in->motor_current_A = m.motor_current_A;
        in->current_new = true;
        n->accel_tick = m.tick;
        return 0;
    }
    case RX_THERMO: {
        rig_thermo_t m;
        if (rig_unpack_thermo(data, &m) != 0) {
            return decode_failed(n);
        }
        in->tc_degc[0] = m.temp_a_degc;
        in->tc_degc[1] = m.temp_b_degc;
        in->tc_flag[0] = m.tc_fault_a;
        in->tc_flag[1] = m.tc_fault_b;
        in->tc_new = true;
        return 0;
    }
    case RX_STATUS: {
        rig_plant_status_t m;
        if (rig_unpack_plant_status(data, &m) != 0) {
            return decode_failed(n);
        }
        n->plant = m;
        in->plant_contact = m.contact;
        return 0;
    }
    case RX_ESTOP: {
        rig_estop_t m;
        if (rig_unpack_estop(data, &m) != 0) {
            return decode_failed(n);
        }
        if (m.estop) {
            n->estop_active = true;
            n->estop_last_us = now_us;
        }
        return 0;
    }
    case RX_CMD: {
        rig_host_cmd_t m;
        if (rig_unpack_host_cmd(data, &m) != 0) {
            return decode_failed(n);
        }
        if (m.request == CTRL_REQ_STOP) {
            n->stop_pending = true; /* before anything queued, which it supersedes */
            n->cmd_superseded += n->cmdq_len;
            n->cmdq_len = 0u;
            return 0;
        }
        if (n->cmdq_len >= RIG_NODE_CMD_QUEUE) {
            inc(&n->cmd_dropped);
            return 0;
        }
        n->cmdq[n->cmdq_len++] = m;
        return 0;
    }
    case RX_SETPOINT: {
        rig_setpoint_t m;
        if (rig_unpack_setpoint(data, &m) != 0) {
            return decode_failed(n);
        }
        in->sp_new = true;
        in->sp_enable[0] = m.enable_a;
        in->sp_enable[1] = m.enable_b;
        in->sp_tref_degc[0] = m.tref_a_degc;
        in->sp_tref_degc[1] = m.tref_b_degc;
        return 0;
    }
    case RX_SCHED_ENTRY: {
        rig_sched_entry_t m;
        if (rig_unpack_sched_entry(data, &m) != 0) {
            ctrl_sched_bad_frame(&n->ctrl);
            return decode_failed(n);
        }
        (void)ctrl_sched_entry(&n->ctrl, m.table, m.index, m.count, m.speed_hz, m.setpoint_degc);
        return 0;
    }
    case RX_SCHED_COMMIT: {
        rig_sched_commit_t m;
        if (rig_unpack_sched_commit(data, &m) != 0) {
            ctrl_sched_bad_frame(&n->ctrl);
            return decode_failed(n);
        }
        (void)ctrl_sched_op(&n->ctrl, m.op, m.table, m.count, m.checksum, m.follow_a, m.follow_b);
        return 0;
    }
    case RX_HEARTBEAT: {
        rig_host_heartbeat_t m;
        if (rig_unpack_host_heartbeat(data, &m) != 0) {
            return decode_failed(n);
        }
        const uint32_t t = host_time(n, now_us);
        const uint32_t tmo = n->ctrl.cal.host_timeout_us;
        if (m.session != n->host_session) {
            const bool live = n->hb_have && (uint32_t)(t - n->hb_last_us) <= tmo;
            if (live && (m.session == n->host_session_old ||
                         (n->session_recent && (uint32_t)(t - n->session_change_us) <= tmo))) {
                /* two sessions live at once: follow neither (a resynchronisation the
                 * last change armed is withdrawn), raise HOST_SESSION */
                for (size_t i = 0; i < sizeof host_channels; ++i) {
                    rig_e2e_rx_unresync(&n->rx, host_channels[i]);
                }
                n->session_conflict = true;
                n->session_conflict_us = t;
                inc(&n->session_conflicts);
                return 0;
            }
            /* the host (re)started: take its counters */
            for (size_t i = 0; i < sizeof host_channels; ++i) {
                rig_e2e_rx_resync(&n->rx, host_channels[i]);
            }
            n->host_session_old = n->host_session;
            n->host_session = m.session;
            n->session_recent = live; /* a restart faster than the timeout: once per timeout */
            n->session_change_us = t;
            inc(&n->session_changes);
        }
        n->hb_have = true;
        n->hb_last_us = t;
        return 0;
    }
    default:
        return 0;
    }
}

static void send(rig_node_t *n, uint32_t id, const uint8_t *buf)
{
    inc(&n->tx_frames);
    if (n->io.tx(n->io.user, id, buf, RIG_E2E_DLC) != 0) {
        inc(&n->tx_fail);
    }
}

static void send_actuators(rig_node_t *n, bool heater, const ctrl_outputs_t *o)
{
    uint8_t buf[8];
    if (heater) {
        const rig_heater_t h = {.tick = n->tick,
                                .duty_a = o->heater_duty[0],
                                .duty_b = o->heater_duty[1],
                                .power_enable_a = o->heater_enable[0],
                                .power_enable_b = o->heater_enable[1]};
        rig_pack_heater(&h, &n->alive[RIG_NODE_TX_HEATER], buf);
        send(n, RIG_ID_CTRL_HEATER, buf);
    }
    const rig_motor_t m = {
        .drive_enable = o->drive_enable, .tick = n->tick, .motor_voltage_V = o->motor_voltage_V};
    rig_pack_motor(&m, &n->alive[RIG_NODE_TX_MOTOR], buf);
    send(n, RIG_ID_CTRL_MOTOR, buf);
}

static void send_telemetry(rig_node_t *n, uint32_t s)
{
    const ctrl_t *c = &n->ctrl;
    uint8_t buf[8];
    if (s % 20u == 0u) {
        const rig_telem_speed_t m = {.state = c->sup.state,
                                     .speed_est_hz = c->speed_hz,
                                     .speed_ref_hz = c->ramp.out,
                                     .motor_voltage_V = n->out.motor_voltage_V};
        rig_pack_telem_speed(&m, &n->alive[RIG_NODE_TX_SPEED], buf);
        send(n, RIG_ID_CTRL_TELEM_SPEED, buf);
    }
    if (s % 20u == 7u) {
        const rig_telem_chamber_t m = {.tref_a_degc = c->ch[0].ref_degc,
                                       .tref_b_degc = c->ch[1].ref_degc,
                                       .duty_a = n->out.heater_duty[0],
                                       .duty_b = n->out.heater_duty[1]};
        rig_pack_telem_chamber(&m, &n->alive[RIG_NODE_TX_CHAMBER], buf);
        send(n, RIG_ID_CTRL_TELEM_CHAMBER, buf);
    }
    if (s % 20u == 14u) {
        const rig_telem_vib_t m = {.amp_alpha_rad = c->vib.amp_alpha_rad,
                                   .amp_beta_rad = c->vib.amp_beta_rad,
                                   .revs = (uint16_t)c->vib.revs};
        rig_pack_telem_vib(&m, &n->alive[RIG_NODE_TX_VIB], buf);
        send(n, RIG_ID_CTRL_TELEM_VIB, buf);
    }
    if (s % 100u == 3u) {
        const rig_ctrl_status_t m = {.state = c->sup.state,
                                     .faults = c->sup.faults,
                                     .uptime_s = (uint16_t)(ctrl_uptime_ms(c) / 1000u)};
        rig_pack_ctrl_status(&m, &n->alive[RIG_NODE_TX_STATUS], buf);
        send(n, RIG_ID_CTRL_STATUS, buf);
    }
    if (s % 100u == 53u) {
        const rig_telem_timing_t m = {.overruns = rig_e2e_sat16(n->overruns),
                                      .jitter_max_us = rig_e2e_sat16(n->jitter_max_us),
                                      .rxq_drops = rig_e2e_sat16(n->rxq_drops)};
        rig_pack_telem_timing(&m, &n->alive[RIG_NODE_TX_TIMING], buf);
        send(n, RIG_ID_CTRL_TELEM_TIMING, buf);
    }
    if (s % 100u == 33u) {
        const tsched_t *t = &c->sched;
        const rig_telem_sched_t m = {.on = t->on,
                                     .active_table = t->active,
                                     .ramp_valid = t->tab[TSCHED_RAMP].n > 0u,
                                     .steady_valid = t->tab[TSCHED_STEADY].n > 0u,
                                     .rejected = t->rejected_flag,
                                     .follow_a = t->follow[0],
                                     .follow_b = t->follow[1],
                                     .last_error = t->last_error,
                                     .index = t->index,
                                     .reject_count = rig_e2e_sat8(t->rejected),
                                     .entry_errors = rig_e2e_sat8(t->entry_errors),
                                     .setpoint_degc = t->setpoint_degc};
        rig_pack_telem_sched(&m, &n->alive[RIG_NODE_TX_SCHED], buf);
        send(n, RIG_ID_CTRL_TELEM_SCHED, buf);
    }
    if (s % 100u == 83u) {
        const rig_e2e_counters_t *k = &n->rx.cnt;
        const rig_telem_rxerr_t m = {.dlc = rig_e2e_sat8(k->wrong_dlc),
                                     .crc = rig_e2e_sat8(k->bad_crc),
                                     .repeat = rig_e2e_sat8(k->repeated),
                                     .skip = rig_e2e_sat8(k->skipped > UINT32_MAX - k->out_of_seq
                                                              ? UINT32_MAX
                                                              : k->skipped + k->out_of_seq),
                                     .unknown = rig_e2e_sat8(k->unknown_id),
                                     .stale = rig_e2e_sat8(k->stale)};
        rig_pack_telem_rxerr(&m, &n->alive[RIG_NODE_TX_RXERR], buf);
        send(n, RIG_ID_CTRL_TELEM_RXERR, buf);
    }
}

void rig_node_step(rig_node_t *n, uint32_t now_us, float dt_s)
{
    ctrl_inputs_t *in = &n->in;
    (void)rig_e2e_rx_poll(&n->rx, now_us);
    in->sensors_fresh = rig_e2e_rx_fresh(&n->rx, RX_ENC) && rig_e2e_rx_fresh(&n->rx, RX_ACCEL);
    in->thermo_fresh = rig_e2e_rx_fresh(&n->rx, RX_THERMO);
    in->plant_alive = rig_e2e_rx_fresh(&n->rx, RX_STATUS);
    uint32_t errs = rig_e2e_error_total(&n->rx.cnt);
    errs = (errs > UINT32_MAX - n->decode_errors) ? UINT32_MAX : errs + n->decode_errors;
    in->rx_errors = errs;
    if (n->estop_active && (uint32_t)(now_us - n->estop_last_us) > RIG_NODE_ESTOP_HOLD_US) {
        n->estop_active = false;
    }
    in->estop = n->estop_active;
    in->overruns = n->overruns;
    const bool lost = !n->hb_have || (uint32_t)(host_time(n, now_us) - n->hb_last_us) >
                                         n->ctrl.cal.host_timeout_us;
    if (lost && n->hb_have) { /* timed out: the next heartbeat is taken on any counter */
        n->hb_have = false;
        rig_e2e_rx_resync(&n->rx, RX_HEARTBEAT);
    }
    in->host_lost = lost;
    const uint32_t ht = host_time(n, now_us);
    if ((uint32_t)(ht - n->session_change_us) > n->ctrl.cal.host_timeout_us) {
        n->session_recent = false;
    }
    if ((uint32_t)(ht - n->session_conflict_us) > n->ctrl.cal.host_timeout_us) {
        n->session_conflict = false;
    }
    in->host_session_conflict = n->session_conflict;
    if (n->stop_pending) {
        in->cmd_new = true;
        in->cmd_request = CTRL_REQ_STOP;
        in->cmd_target_hz = 0.0f;
        in->cmd_ramp_hz_s = 0.0f;
        n->stop_pending = false;
    } else if (n->cmdq_len > 0u) {
        in->cmd_new = true;
        in->cmd_request = n->cmdq[0].request;
        in->cmd_target_hz = n->cmdq[0].target_speed_hz;
        in->cmd_ramp_hz_s = n->cmdq[0].ramp_rate_hz_s;
        for (uint32_t i = 1; i < n->cmdq_len; ++i) {
            n->cmdq[i - 1u] = n->cmdq[i];
        }
        --n->cmdq_len;
    }

    ctrl_step(&n->ctrl, in, dt_s, &n->out);

    in->enc_new = false;
    in->accel_new = false;
    in->current_new = false;
    in->tc_new = false;
    in->cmd_new = false;
    in->sp_new = false;
    in->cmd_rate_high = false;

    const uint32_t s = n->lockstep ? n->tick_phase : n->sched_phase;
    send_actuators(n, s % 10u == 0u, &n->out);
    send_telemetry(n, s);
    ++n->sched;
    n->sched_phase = (uint8_t)((n->sched_phase + 1u) % 100u);
}

void rig_node_send_safe(rig_node_t *n)
{
    const ctrl_outputs_t zero = {0};
    send_actuators(n, true, &zero);
}

void rig_node_set_timing(rig_node_t *n, uint32_t overruns, uint32_t jitter_max_us,
                         uint32_t rxq_drops)
{
    n->overruns = overruns;
    n->jitter_max_us = jitter_max_us;
    n->rxq_drops = rxq_drops;
}

int rig_node_set_timeouts(rig_node_t *n, uint32_t sensor_us, uint32_t thermo_us, uint32_t hb_us)
{
    const uint32_t v[3] = {sensor_us, thermo_us, hb_us};
    for (int i = 0; i < 3; ++i) {
        if (v[i] != 0u && (v[i] < 2000u || v[i] >= 0x80000000u)) {
            return -RIG_EINVAL;
        }
    }
    if (sensor_us != 0u) {
        n->spec[RX_ENC].timeout_us = sensor_us;
        n->spec[RX_ACCEL].timeout_us = sensor_us;
    }
    if (thermo_us != 0u) {
        n->spec[RX_THERMO].timeout_us = thermo_us;
    }
    if (hb_us != 0u) {
        n->spec[RX_STATUS].timeout_us = hb_us;
    }
    return 0;
}

void rig_node_set_host_clock(rig_node_t *n, uint32_t now_us)
{
    n->host_clock_set = true;
    n->host_now_us = now_us;
}

void rig_node_set_bus_off(rig_node_t *n, bool bus_off)
{
    n->in.bus_off = bus_off;
}

void rig_node_estop_input(rig_node_t *n, uint32_t now_us)
{
    n->estop_active = true;
    n->estop_last_us = now_us;
}
