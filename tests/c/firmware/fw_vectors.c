/*
 * fw_vectors: decode/re-encode CAN frames with the firmware's codec, for
 * tests/python/firmware/test_codec_vectors.py (generated C vs cantools on the same vectors).
 *
 * stdin:  one frame per line: "<id hex> <16 hex digits>"
 * stdout: one line per frame: "<id hex> <crc ok 0|1> <rc> <hex re-packed> Sig=value ..."
 *         values in DBC units (signal names as in rig.dbc); the frame is re-packed from the
 *         decoded values with the frame's own alive counter. rc = unpack return code.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rig_proto.h"

static void hex(const uint8_t *b, char *out)
{
    for (int i = 0; i < 8; ++i) {
        sprintf(out + 2 * i, "%02x", b[i]);
    }
}

int main(void)
{
    char line[256];
    while (fgets(line, sizeof line, stdin) != NULL) {
        unsigned id;
        char h[17];
        if (sscanf(line, "%x %16s", &id, h) != 2 || strlen(h) != 16) {
            fprintf(stderr, "fw_vectors: bad line: %s", line);
            return 2;
        }
        uint8_t in[8], out[8] = {0};
        for (int i = 0; i < 8; ++i) {
            char byte[3] = {h[2 * i], h[2 * i + 1], 0};
            in[i] = (uint8_t)strtoul(byte, NULL, 16);
        }
        const int crc_ok = rig_e2e_frame_crc(id, in) == in[0];
        uint8_t alive = rig_e2e_alive(in);
        char vals[200] = "";
        int rc = -99;
        switch (id) {
        case RIG_ID_HOST_ESTOP: {
            rig_estop_t m;
            if ((rc = rig_unpack_estop(in, &m)) == 0) {
                rig_pack_estop(&m, &alive, out);
                snprintf(vals, sizeof vals, "EStop=%d", m.estop);
            }
            break;
        }
        case RIG_ID_HOST_HEARTBEAT: {
            rig_host_heartbeat_t m;
            if ((rc = rig_unpack_host_heartbeat(in, &m)) == 0) {
                rig_pack_host_heartbeat(&m, &alive, out);
                snprintf(vals, sizeof vals, "Session=%lu", (unsigned long)m.session);
            }
            break;
        }
        case RIG_ID_CTRL_STATUS: {
            rig_ctrl_status_t m;
            if ((rc = rig_unpack_ctrl_status(in, &m)) == 0) {
                rig_pack_ctrl_status(&m, &alive, out);
                snprintf(vals, sizeof vals, "State=%u Faults=%lu Uptime=%u", m.state,
                         (unsigned long)m.faults, m.uptime_s);
            }
            break;
        }
        case RIG_ID_PLANT_STATUS: {
            rig_plant_status_t m;
            if ((rc = rig_unpack_plant_status(in, &m)) == 0) {
                rig_pack_plant_status(&m, &alive, out);
                snprintf(vals, sizeof vals,
                         "Contact=%d Tick=%u RxErrDlc=%u RxErrCrc=%u RxErrSeq=%u RxErrOther=%u",
                         m.contact, m.tick, m.rx_dlc, m.rx_crc, m.rx_seq, m.rx_other);
            }
            break;
        }
        case RIG_ID_CTRL_MOTOR: {
            rig_motor_t m;
            if ((rc = rig_unpack_motor(in, &m)) == 0) {
                rig_pack_motor(&m, &alive, out);
                snprintf(vals, sizeof vals, "DriveEnable=%d Tick=%u MotorVoltage=%.9g",
                         m.drive_enable, m.tick, (double)m.motor_voltage_V);
            }
            break;
        }
        case RIG_ID_CTRL_HEATER: {
            rig_heater_t m;
            if ((rc = rig_unpack_heater(in, &m)) == 0) {
                rig_pack_heater(&m, &alive, out);
                snprintf(vals, sizeof vals,
                         "Tick=%u DutyA=%.9g DutyB=%.9g PowerEnableA=%d PowerEnableB=%d", m.tick,
                         100.0 * (double)m.duty_a, 100.0 * (double)m.duty_b,
                         m.power_enable_a ? 1 : 0, m.power_enable_b ? 1 : 0);
            }
            break;
        }
        case RIG_ID_PLANT_ENC_PROBE: {
            rig_enc_probe_t m;
            if ((rc = rig_unpack_enc_probe(in, &m)) == 0) {
                rig_pack_enc_probe(&m, &alive, out);
                snprintf(vals, sizeof vals, "EncoderCount=%u Tick=%u ProbeX=%.9g ProbeY=%.9g",
                         m.encoder_low, m.tick, 1e6 * (double)m.probe_x_m,
                         1e6 * (double)m.probe_y_m);
            }
            break;
        }
        case RIG_ID_PLANT_ACCEL: {
            rig_accel_t m;
            if ((rc = rig_unpack_accel(in, &m)) == 0) {
                rig_pack_accel(&m, &alive, out);
                snprintf(vals, sizeof vals, "Tick=%u AccelX=%.9g AccelY=%.9g MotorCurrent=%.9g",
                         m.tick, (double)m.accel_x_m_s2, (double)m.accel_y_m_s2,
                         (double)m.motor_current_A);
            }
            break;
        }
        case RIG_ID_PLANT_THERMO: {
            rig_thermo_t m;
            if ((rc = rig_unpack_thermo(in, &m)) == 0) {
                rig_pack_thermo(&m, &alive, out);
                snprintf(vals, sizeof vals, "TcFaultA=%d TcFaultB=%d Tick=%u TempA=%.9g TempB=%.9g",
                         m.tc_fault_a, m.tc_fault_b, m.tick, (double)m.temp_a_degc,
                         (double)m.temp_b_degc);
            }
            break;
        }
        case RIG_ID_HOST_CMD: {
            rig_host_cmd_t m;
            if ((rc = rig_unpack_host_cmd(in, &m)) == 0) {
                rig_pack_host_cmd(&m, &alive, out);
                snprintf(vals, sizeof vals, "Request=%u TargetSpeed=%.9g RampRate=%.9g", m.request,
                         (double)m.target_speed_hz, (double)m.ramp_rate_hz_s);
            }
            break;
        }
        case RIG_ID_HOST_SETPOINT: {
            rig_setpoint_t m;
            if ((rc = rig_unpack_setpoint(in, &m)) == 0) {
                rig_pack_setpoint(&m, &alive, out);
                snprintf(vals, sizeof vals, "EnableA=%d EnableB=%d TrefA=%.9g TrefB=%.9g",
                         m.enable_a, m.enable_b, (double)m.tref_a_degc, (double)m.tref_b_degc);
            }
            break;
        }
        case RIG_ID_CTRL_TELEM_SPEED: {
            rig_telem_speed_t m;
            if ((rc = rig_unpack_telem_speed(in, &m)) == 0) {
                rig_pack_telem_speed(&m, &alive, out);
                snprintf(vals, sizeof vals,
                         "State=%u SpeedEst=%.9g SpeedRef=%.9g MotorVoltage=%.9g", m.state,
                         (double)m.speed_est_hz, (double)m.speed_ref_hz, (double)m.motor_voltage_V);
            }
            break;
        }
        case RIG_ID_CTRL_TELEM_CHAMBER: {
            rig_telem_chamber_t m;
            if ((rc = rig_unpack_telem_chamber(in, &m)) == 0) {
                rig_pack_telem_chamber(&m, &alive, out);
                snprintf(vals, sizeof vals, "TrefA=%.9g TrefB=%.9g DutyA=%.9g DutyB=%.9g",
                         (double)m.tref_a_degc, (double)m.tref_b_degc, 100.0 * (double)m.duty_a,
                         100.0 * (double)m.duty_b);
            }
            break;
        }
        case RIG_ID_CTRL_TELEM_VIB: {
            rig_telem_vib_t m;
            if ((rc = rig_unpack_telem_vib(in, &m)) == 0) {
                rig_pack_telem_vib(&m, &alive, out);
                snprintf(vals, sizeof vals, "AmpAlpha=%.9g AmpBeta=%.9g RevCount=%u",
                         57.29577951308232 * (double)m.amp_alpha_rad,
                         57.29577951308232 * (double)m.amp_beta_rad, m.revs);
            }
            break;
        }
        case RIG_ID_CTRL_TELEM_TIMING: {
            rig_telem_timing_t m;
            if ((rc = rig_unpack_telem_timing(in, &m)) == 0) {
                rig_pack_telem_timing(&m, &alive, out);
                snprintf(vals, sizeof vals, "Overruns=%u JitterMax=%u RxqDrops=%u", m.overruns,
                         m.jitter_max_us, m.rxq_drops);
            }
            break;
        }
        case RIG_ID_CTRL_TELEM_RXERR: {
            rig_telem_rxerr_t m;
            if ((rc = rig_unpack_telem_rxerr(in, &m)) == 0) {
                rig_pack_telem_rxerr(&m, &alive, out);
                snprintf(vals, sizeof vals,
                         "RxErrDlc=%u RxErrCrc=%u RxErrRepeat=%u RxErrSkip=%u RxErrUnknown=%u "
                         "RxErrStale=%u",
                         m.dlc, m.crc, m.repeat, m.skip, m.unknown, m.stale);
            }
            break;
        }
        case RIG_ID_HOST_SCHED_ENTRY: {
            rig_sched_entry_t m;
            if ((rc = rig_unpack_sched_entry(in, &m)) == 0) {
                rig_pack_sched_entry(&m, &alive, out);
                snprintf(vals, sizeof vals,
                         "Table=%u Index=%u Count=%u SpeedHz=%.9g SetpointDegc=%.9g", m.table,
                         m.index, m.count, (double)m.speed_hz, (double)m.setpoint_degc);
            }
            break;
        }
        case RIG_ID_HOST_SCHED_COMMIT: {
            rig_sched_commit_t m;
            if ((rc = rig_unpack_sched_commit(in, &m)) == 0) {
                rig_pack_sched_commit(&m, &alive, out);
                snprintf(vals, sizeof vals,
                         "Op=%u Table=%u FollowA=%d FollowB=%d Count=%u Checksum=%u", m.op, m.table,
                         m.follow_a, m.follow_b, m.count, m.checksum);
            }
            break;
        }
        case RIG_ID_CTRL_TELEM_SCHED: {
            rig_telem_sched_t m;
            if ((rc = rig_unpack_telem_sched(in, &m)) == 0) {
                rig_pack_telem_sched(&m, &alive, out);
                snprintf(vals, sizeof vals,
                         "On=%d ActiveTable=%u RampValid=%d SteadyValid=%d Rejected=%d "
                         "FollowA=%d FollowB=%d LastError=%u Index=%u RejectCount=%u "
                         "EntryErrors=%u Setpoint=%.9g",
                         m.on, m.active_table, m.ramp_valid, m.steady_valid, m.rejected, m.follow_a,
                         m.follow_b, m.last_error, m.index, m.reject_count, m.entry_errors,
                         (double)m.setpoint_degc);
            }
            break;
        }
        default:
            break;
        }
        char ho[17];
        hex(out, ho);
        printf("%x %d %d %s %s\n", id, crc_ok, rc, ho, vals);
    }
    return 0;
}
