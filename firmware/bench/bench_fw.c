/*
 * bench_fw: the workload of one 1 kHz controller tick, for `make bench-firmware`
 * (callgrind counts the instructions; this program only runs the work).
 *
 * A synthetic plant feeds the controller node the frames of each tick in lockstep: every tick
 * PLANT_ACCEL + PLANT_ENC_PROBE, every 10th PLANT_THERMO and PLANT_STATUS, every 100th the
 * host's HOST_HEARTBEAT. Its shaft is the controller's own drive model (motor_* calibration:
 * armature current from the last voltage and the back-EMF, Coulomb and viscous drag), so the
 * speed follows the controller's ramp to 10 Hz and the motor guard's checks agree with the
 * encoder; probes and accelerometers show the once-per-revolution whirl of a sound rotor
 * (tests/c/firmware/whirl.h); thermocouples sit near 30/70 degC. The node validates, decodes,
 * steps the core (RUN, both chambers on, the set-point schedule on) and packs its frames. The
 * plant's frames are generated outside the measured functions: node_ticks() (the controller's
 * full tick: rx + step + tx) and core_steps() (ctrl_step only).
 *
 * The same program runs on x86-64 under callgrind (which counts inside those two functions)
 * and on the emulated Cortex-M4F (boards/mps2_an386/bench_counter.c defines the hooks below
 * around each measured call: a timer that qemu's -icount makes an instruction counter).
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#include "rig_node.h"
#include "../../tests/c/firmware/whirl.h"

static uint32_t sink;

static int tx_hook(void *user, uint32_t id, const uint8_t *data, uint8_t dlc)
{
    (void)user;
    sink += id + data[0] + dlc;
    return 0;
}

#define DELAY_MAX_TICKS 1000u /* [ms] longest heater -> air transport delay modelled */
static const float START_DEGC[CTRL_N_CHAMBERS] = {30.0f, 70.0f};

typedef struct {
    uint8_t al_enc, al_acc, al_th, al_st, al_hb;
    uint16_t tick;
    float w_rad_s; /* [rad/s] shaft speed */
    float i_A;     /* [A] armature current of the last tick */
    double pos;    /* [counts] shaft angle (2000 counts/rev) */
    uint32_t rng;
    const rig_node_t *node; /* the controller: its last output drives the shaft and heaters */
    float air_degc[CTRL_N_CHAMBERS];                 /* [degC] chamber air */
    float tc_degc[CTRL_N_CHAMBERS];                  /* [degC] thermocouple (lags the air) */
    float power_W[CTRL_N_CHAMBERS][DELAY_MAX_TICKS]; /* heater power on its way to the air */
    unsigned delay_at, delay_ticks;                  /* [ms] the calibration's heater_delay_s */
} plant_t;

#define COUNTS_PER_RAD (2000.0f / 6.28318531f)

/* the chambers in steady state at START_DEGC: the heaters cover the losses */
static void plant_chambers_init(plant_t *p)
{
    const chamber_cfg_t *c = &p->node->ctrl.cal.chamber;
    const float delay_ms = 1000.0f * p->node->ctrl.cal.heater_delay_s + 0.5f;
    p->delay_ticks = delay_ms < 1.0f                     ? 1u
                     : delay_ms > (float)DELAY_MAX_TICKS ? DELAY_MAX_TICKS
                                                         : (unsigned)delay_ms;
    for (unsigned ch = 0; ch < CTRL_N_CHAMBERS; ++ch) {
        p->air_degc[ch] = p->tc_degc[ch] = START_DEGC[ch];
        for (unsigned i = 0; i < p->delay_ticks; ++i) {
            p->power_W[ch][i] = c->model_G_W_K * (START_DEGC[ch] - c->ambient_degc);
        }
    }
}

/* one 1 ms tick of the chambers: the controller's model (heat capacity, loss to ambient,
 * transport delay, thermocouple lag), driven by the heater power it applies */
static void plant_chambers_step(plant_t *p)
{
    const ctrl_calib_t *k = &p->node->ctrl.cal;
    const ctrl_outputs_t *o = &p->node->out;
    for (unsigned ch = 0; ch < CTRL_N_CHAMBERS; ++ch) {
        const float late_W = p->power_W[ch][p->delay_at];
        p->power_W[ch][p->delay_at] =
            o->heater_enable[ch] ? o->heater_duty[ch] * k->chamber.heater_max_W : 0.0f;
        const float loss_W = k->chamber.model_G_W_K * (p->air_degc[ch] - k->chamber.ambient_degc);
        p->air_degc[ch] += 0.001f * (late_W - loss_W) / k->chamber.model_C_J_K;
        p->tc_degc[ch] += 0.001f * (p->air_degc[ch] - p->tc_degc[ch]) / k->heater_tc_lag_s;
    }
    p->delay_at = (p->delay_at + 1u) % p->delay_ticks;
}

/* one 1 ms tick of the shaft under the controller's last output (explicit Euler) */
static void plant_shaft_step(plant_t *p)
{
    const ctrl_calib_t *k = &p->node->ctrl.cal;
    const ctrl_outputs_t *o = &p->node->out;
    const float w = p->w_rad_s;
    p->i_A =
        o->drive_enable ? (o->motor_voltage_V - k->motor_ke_V_s_rad * w) / k->motor_R_ohm : 0.0f;
    const float aw = w < 0.0f ? -w : w;
    const float drag_N_m = k->motor_b_N_m_s * w + k->motor_Tc_N_m * w / (aw + k->motor_w0_rad_s);
    p->w_rad_s = w + 0.001f * (k->motor_kt_N_m_A * p->i_A - drag_N_m) / k->motor_J_kg_m2;
    p->pos += (double)(p->w_rad_s * 0.001f * COUNTS_PER_RAD);
}

static float noise(plant_t *p)
{
    p->rng = p->rng * 1664525u + 1013904223u;
    return (float)((int32_t)(p->rng >> 8) - (1 << 23)) * (1.0f / (float)(1 << 23));
}

typedef struct {
    uint32_t id;
    uint8_t data[8];
} frame_t;

#define MAX_FRAMES_PER_TICK 5
static frame_t frames[MAX_FRAMES_PER_TICK];

/* the plant's frames of one tick into frames[] (not measured: the plant is another node) */
static size_t plant_tick_frames(plant_t *p)
{
    size_t n = 0;
    plant_shaft_step(p);
    plant_chambers_step(p);
    const whirl_t wh = whirl((uint32_t)(int64_t)p->pos);
    if (p->tick % 100 == 50) {
        const rig_host_heartbeat_t hb = {.session = 0xBE4Cu};
        frames[n].id = RIG_ID_HOST_HEARTBEAT;
        rig_pack_host_heartbeat(&hb, &p->al_hb, frames[n++].data);
    }
    if (p->tick % 10 == 0) {
        const rig_thermo_t th = {.tick = p->tick,
                                 .temp_a_degc = p->tc_degc[0] + 0.01f * noise(p),
                                 .temp_b_degc = p->tc_degc[1] + 0.01f * noise(p)};
        frames[n].id = RIG_ID_PLANT_THERMO;
        rig_pack_thermo(&th, &p->al_th, frames[n++].data);
    }
    if (p->tick % 10 == 5) {
        const rig_plant_status_t st = {.tick = p->tick};
        frames[n].id = RIG_ID_PLANT_STATUS;
        rig_pack_plant_status(&st, &p->al_st, frames[n++].data);
    }
    const rig_accel_t ac = {.tick = p->tick,
                            .accel_x_m_s2 = wh.accel_x_m_s2 + 0.05f * noise(p),
                            .accel_y_m_s2 = wh.accel_y_m_s2 + 0.05f * noise(p),
                            .motor_current_A = p->i_A};
    frames[n].id = RIG_ID_PLANT_ACCEL;
    rig_pack_accel(&ac, &p->al_acc, frames[n++].data);
    const uint32_t count = (uint32_t)(int64_t)p->pos;
    const rig_enc_probe_t ep = {.encoder_low = (uint16_t)(count & RIG_ENC_WIRE_MASK),
                                .tick = p->tick,
                                .probe_x_m = wh.probe_x_m + 1e-6f * noise(p),
                                .probe_y_m = wh.probe_y_m + 1e-6f * noise(p)};
    frames[n].id = RIG_ID_PLANT_ENC_PROBE;
    rig_pack_enc_probe(&ep, &p->al_enc, frames[n++].data);
    ++p->tick;
    return n;
}

/* Measurement hooks around the measured calls (BENCH_NODE, BENCH_CORE); empty on the host
 * (callgrind needs none). bench_report prints what the hooks measured. */
enum { BENCH_NODE, BENCH_CORE };
__attribute__((weak)) void bench_begin(int which);
__attribute__((weak)) void bench_end(int which);
__attribute__((weak)) void bench_report(void);
__attribute__((weak)) void bench_begin(int which)
{
    (void)which;
}
__attribute__((weak)) void bench_end(int which)
{
    (void)which;
}
__attribute__((weak)) void bench_report(void) {}

__attribute__((noinline)) void node_ticks(rig_node_t *n, size_t n_frames);
__attribute__((noinline)) void core_steps(ctrl_t *c, ctrl_inputs_t *in, int steps);

/* the controller's whole work per tick: validate + decode the frames, step, pack + send */
void node_ticks(rig_node_t *n, size_t n_frames)
{
    for (size_t i = 0; i < n_frames; ++i) {
        if (rig_node_rx(n, frames[i].id, frames[i].data, 8, rig_node_tick_time_us(n)) ==
            RIG_NODE_TICK) {
            rig_node_step(n, rig_node_tick_time_us(n), 0.001f);
        }
    }
}

void core_steps(ctrl_t *c, ctrl_inputs_t *in, int steps)
{
    ctrl_outputs_t o;
    for (int i = 0; i < steps; ++i) {
        in->encoder_count += 20u;
        in->enc_new = true;
        in->tc_new = (i % 10) == 0;
        ctrl_step(c, in, 0.001f, &o);
        sink += (uint32_t)o.drive_enable;
    }
}

/* tick by tick: the plant's next frames follow the controller's last output */
static void run_ticks(plant_t *p, rig_node_t *n, int ticks)
{
    for (int t = 0; t < ticks; ++t) {
        const size_t n_frames = plant_tick_frames(p);
        bench_begin(BENCH_NODE);
        node_ticks(n, n_frames);
        bench_end(BENCH_NODE);
    }
}

int main(int argc, char **argv)
{
    const int ticks = argc > 1 ? atoi(argv[1]) : 10000;
    static rig_node_t node;
    static plant_t plant = {.rng = 12345u, .node = &node};
    const rig_node_io_t io = {.tx = tx_hook, .user = NULL};
    (void)rig_node_init(&node, NULL, &io, true);
    plant_chambers_init(&plant);
    run_ticks(&plant, &node, 300); /* boot */
    uint8_t b[8];
    uint8_t al = 0;
    const rig_host_cmd_t cmd = {
        .request = CTRL_REQ_RUN, .target_speed_hz = 10.0f, .ramp_rate_hz_s = 5.0f};
    rig_pack_host_cmd(&cmd, &al, b);
    (void)rig_node_rx(&node, RIG_ID_HOST_CMD, b, 8, 0);
    const rig_setpoint_t sp = {
        .enable_a = true, .enable_b = true, .tref_a_degc = 30.0f, .tref_b_degc = 70.0f};
    rig_pack_setpoint(&sp, &al, b);
    (void)rig_node_rx(&node, RIG_ID_HOST_SETPOINT, b, 8, 0);
    run_ticks(&plant, &node, 10);
    /* the set-point schedule on (the planner's 12-entry steady table: the look-up cost of the
     * longest realistic table is in every figure below) */
    static const float hz[12] = {0.0f,  6.53f,  6.85f,  7.03f,  9.15f,  9.51f,
                                 9.93f, 10.43f, 12.77f, 12.85f, 12.97f, 13.27f};
    static const float degc[12] = {70.0f, 30.0f, 40.0f, 30.0f, 40.0f, 50.0f,
                                   60.0f, 70.0f, 50.0f, 60.0f, 70.0f, 50.0f};
    uint16_t mhz[12], cdeg[12];
    uint8_t al_e = 0, al_c = 0;
    for (uint8_t i = 0; i < 12; ++i) {
        mhz[i] = (uint16_t)(hz[i] * 1000.0f + 0.5f);
        cdeg[i] = (uint16_t)(degc[i] * 100.0f + 0.5f);
        const rig_sched_entry_t e = {.table = 1,
                                     .index = i,
                                     .count = 12,
                                     .speed_hz = (float)mhz[i] * 0.001f,
                                     .setpoint_degc = (float)cdeg[i] * 0.01f};
        rig_pack_sched_entry(&e, &al_e, b);
        (void)rig_node_rx(&node, RIG_ID_HOST_SCHED_ENTRY, b, 8, 0);
    }
    const rig_sched_commit_t commit = {
        .op = 0, .table = 1, .count = 12, .checksum = tsched_checksum(1, 12, mhz, cdeg)};
    rig_pack_sched_commit(&commit, &al_c, b);
    (void)rig_node_rx(&node, RIG_ID_HOST_SCHED_COMMIT, b, 8, 0);
    const rig_sched_commit_t on = {.op = 1, .follow_a = true, .follow_b = true};
    rig_pack_sched_commit(&on, &al_c, b);
    (void)rig_node_rx(&node, RIG_ID_HOST_SCHED_COMMIT, b, 8, 0);
    run_ticks(&plant, &node, 3000); /* spin up */
    if (!node.ctrl.sched.on) {
        fprintf(stderr, "bench_fw: schedule not on (last error %u)\n",
                (unsigned)node.ctrl.sched.last_error);
        return 1;
    }
    if (node.ctrl.sup.state != CTRL_STATE_RUN) {
        fprintf(stderr, "bench_fw: controller not in RUN (state %u, faults 0x%x)\n",
                (unsigned)node.ctrl.sup.state, (unsigned)node.ctrl.sup.faults);
        return 1;
    }
    run_ticks(&plant, &node, ticks);
    static ctrl_t c2;
    c2 = node.ctrl;
    ctrl_inputs_t in = node.in;
    in.cmd_new = false;
    in.sp_new = false;
    bench_begin(BENCH_CORE);
    core_steps(&c2, &in, ticks);
    bench_end(BENCH_CORE);
    bench_report();
    printf("ticks %d state %u faults 0x%x sink %u\n", ticks, (unsigned)node.ctrl.sup.state,
           (unsigned)node.ctrl.sup.faults, (unsigned)sink);
    return 0;
}
