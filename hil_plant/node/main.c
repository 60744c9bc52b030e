/*
 * hil_plant - the HIL plant on a SocketCAN bus.
 *
 * Runs the plant library (hil_plant/include/hil_plant/plant.h) in a 1 kHz I/O loop, sends its
 * sensors as the DBC frames of firmware/rig.dbc, drives the motor and heaters from the
 * controller's frames (logic in node.c) and publishes the full ground truth on LCM channel
 * PLANT_TRUTH (lcm_types/plant_truth_t.lcm) every tick.
 *
 *   --mode realtime   absolute-time 1 kHz loop (CLOCK_MONOTONIC, TIMER_ABSTIME), 10 physics
 *                     sub-steps per tick; overruns counted; wake-up latency histogram at exit
 *   --mode lockstep   after sending tick n, wait for the controller's CTRL_MOTOR for tick n,
 *                     then step; on timeout hold the last command and count a miss; after
 *                     --lost-after misses in a row apply the safe state (0 V, heaters off)
 *
 * It also subscribes to LCM channel HOST_CMD for the one plant-side command, CMD_RELEASE
 * (release test: the rotor is set to tilt release_alpha_rad at rest, |alpha| <= 5 deg);
 * every other command is for the controller and ignored here. On LCM channel
 * PLANT_FAULT_CMD (lcm_types/plant_fault_t.lcm) it takes fault injections (INJECT with a
 * spec, CLEAR) between two steps; every onset and end goes to stderr and, with its plant tick
 * and time, to channel PLANT_FAULT, and PLANT_TRUTH.fault_active has the active kinds. The
 * bus kinds act on the frames it sends (bus_silent, bus_loss, bus_babble, clock_late,
 * clock_frozen; hil_plant/README.md "Fault injection").
 *
 * Exit status (README.md): 0 clean stop (duration reached or SIGINT/SIGTERM), 2 bad arguments
 * or setup, 3 run-time error (CAN interface gone, plant non-finite). A summary goes to stderr and,
 * with --stats FILE, as JSON to FILE.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <getopt.h>
#include <lcm/lcm.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "can_linux.h"
#include "cli_args.h"
#include "hil_plant/plant.h"
#include "lcm_types/rig_host_command_t.h"
#include "lcm_types/rig_plant_fault_t.h"
#include "lcm_types/rig_plant_truth_t.h"
#include "node.h"
#include "rigcan.h"
#include "rt_hist.h"
#include "rt_setup.h"
#include "stop_signal.h"

#define PERIOD_NS RT_PERIOD_1KHZ_NS
#define RCVBUF    (4 * 1024 * 1024)
#define TX_TRIES  10 /* sends of one frame on a full tx queue, 1 ms wait for room each */

typedef struct {
    const char *channel;
    const char *config;
    const char *params_path; /* plant config file on top of config, or NULL */
    hil_node_mode_t mode;
    bool have_mode; /* --mode was given (it is required) */
    double duration_s;
    uint64_t seed;
    double temp_degc;
    double lockstep_timeout_ms;
    long lost_after;
    double lost_after_ms;
    const char *lcm_url;
    bool no_lcm;
    long truth_every;
    const char *stats_path;
    bool rt;
    double wait_controller_s;
} options_t;

static rt_hist_t g_lat; /* [us] real time: wake-up lateness; lockstep: sensor -> command */
static plant_t g_plant;

static uint32_t now_us32(void)
{
    return (uint32_t)((uint64_t)(rt_mono_ns() / 1000) & 0xFFFFFFFFu);
}

static const char USAGE[] =
    "usage: hil_plant -c IFACE --config steel|sma [--params FILE]\n"
    "         --mode realtime|lockstep\n"
    "         [--duration-s S] [--seed N] [--temp-degc T] [--lockstep-timeout-ms MS]\n"
    "         [--lost-after N] [--lost-after-ms MS] [--lcm-url URL | --no-lcm]\n"
    "         [--truth-every N]\n"
    "         [--stats FILE] [--no-rt] [--wait-controller-s S]\n"
    "  --config steel|sma      builtin plant parameters\n"
    "  --params FILE           plant config file on top (format: hil_plant/README.md)\n"
    "  --duration-s S          simulated seconds to run, 0..1e7, 0 = until\n"
    "                          SIGINT/SIGTERM (0)\n"
    "  --seed N                plant noise seed, 0..2^64-1 (1)\n"
    "  --temp-degc T           initial air/spring/magnet temperature, -20..120 degC (30)\n"
    "  --lockstep-timeout-ms   wait for the controller's frame per tick, 0.001..60000\n"
    "                          (100)\n"
    "  --lost-after N          misses in a row before the safe state, 1..1000000\n"
    "                          (lockstep 3, real time 20 = 20 ms)\n"
    "  --lost-after-ms MS      also safe state at a miss MS after the last accepted\n"
    "                          command, 0..1000000 (0 = off) (0)\n"
    "  --truth-every N         publish PLANT_TRUTH every N ticks, 1..1000000 (1)\n"
    "  --wait-controller-s S   lockstep: resend tick 0 until the controller answers,\n"
    "                          give up after S s, 0..86400 (0 = wait forever) (30)\n";

#define PROG           "hil_plant"
#define DURATION_MAX_S 1e7   /* [s] --duration-s, as rig_ctrl and rig bridge/log */
#define TEMP_MIN_DEGC  -20.0 /* [degC] --temp-degc, as hil_plant_sim and rig_sil */
#define TEMP_MAX_DEGC  120.0
#define COUNT_MAX      1000000L

enum {
    OPT_CONFIG = 256,
    OPT_PARAMS,
    OPT_MODE,
    OPT_DURATION_S,
    OPT_SEED,
    OPT_TEMP_DEGC,
    OPT_LOCKSTEP_TIMEOUT_MS,
    OPT_LOST_AFTER,
    OPT_LOST_AFTER_MS,
    OPT_LCM_URL,
    OPT_NO_LCM,
    OPT_TRUTH_EVERY,
    OPT_STATS,
    OPT_NO_RT,
    OPT_WAIT_CONTROLLER_S,
};

static const struct option LONG_OPTIONS[] = {
    {"channel", required_argument, NULL, 'c'},
    {"config", required_argument, NULL, OPT_CONFIG},
    {"params", required_argument, NULL, OPT_PARAMS},
    {"mode", required_argument, NULL, OPT_MODE},
    {"duration-s", required_argument, NULL, OPT_DURATION_S},
    {"seed", required_argument, NULL, OPT_SEED},
    {"temp-degc", required_argument, NULL, OPT_TEMP_DEGC},
    {"lockstep-timeout-ms", required_argument, NULL, OPT_LOCKSTEP_TIMEOUT_MS},
    {"lost-after", required_argument, NULL, OPT_LOST_AFTER},
    {"lost-after-ms", required_argument, NULL, OPT_LOST_AFTER_MS},
    {"lcm-url", required_argument, NULL, OPT_LCM_URL},
    {"no-lcm", no_argument, NULL, OPT_NO_LCM},
    {"truth-every", required_argument, NULL, OPT_TRUTH_EVERY},
    {"stats", required_argument, NULL, OPT_STATS},
    {"no-rt", no_argument, NULL, OPT_NO_RT},
    {"wait-controller-s", required_argument, NULL, OPT_WAIT_CONTROLLER_S},
    {"help", no_argument, NULL, 'h'},
    {NULL, 0, NULL, 0},
};

/* One number option in its range; 0 or a negative errno after a message. */
static int parse_number_option(int opt, const char *v, options_t *o)
{
    switch (opt) {
    case OPT_DURATION_S:
        return cli_double(PROG, "--duration-s", v, 0.0, DURATION_MAX_S, "s", &o->duration_s);
    case OPT_SEED:
        return cli_u64(PROG, "--seed", v, 0, UINT64_MAX, &o->seed);
    case OPT_TEMP_DEGC:
        return cli_double(PROG, "--temp-degc", v, TEMP_MIN_DEGC, TEMP_MAX_DEGC, "degC",
                          &o->temp_degc);
    case OPT_LOCKSTEP_TIMEOUT_MS:
        return cli_double(PROG, "--lockstep-timeout-ms", v, 1e-3, 60000.0, "ms",
                          &o->lockstep_timeout_ms);
    case OPT_LOST_AFTER:
        return cli_long(PROG, "--lost-after", v, 1, COUNT_MAX, &o->lost_after);
    case OPT_LOST_AFTER_MS:
        return cli_double(PROG, "--lost-after-ms", v, 0.0, 1e6, "ms", &o->lost_after_ms);
    case OPT_TRUTH_EVERY:
        return cli_long(PROG, "--truth-every", v, 1, COUNT_MAX, &o->truth_every);
    case OPT_WAIT_CONTROLLER_S:
        return cli_double(PROG, "--wait-controller-s", v, 0.0, 86400.0, "s", &o->wait_controller_s);
    default:
        fprintf(stderr, PROG ": unknown option (see " PROG " --help)\n");
        return -EINVAL;
    }
}

/* One option; 0, or RIG_EXIT_USAGE or a negative errno after a message. */
static int parse_option(int opt, const char *v, void *user)
{
    options_t *o = user;
    switch (opt) {
    case 'c':
        o->channel = v;
        break;
    case OPT_CONFIG:
        if (strcmp(v, "steel") != 0 && strcmp(v, "sma") != 0) {
            fprintf(stderr,
                    PROG ": --config must be steel or sma, not '%s' (a config file goes to "
                         "--params FILE)\n",
                    v);
            return RIG_EXIT_USAGE;
        }
        o->config = v;
        break;
    case OPT_PARAMS:
        o->params_path = v;
        break;
    case OPT_MODE:
        o->have_mode = true;
        if (strcmp(v, "realtime") == 0) {
            o->mode = HIL_NODE_REALTIME;
        } else if (strcmp(v, "lockstep") == 0) {
            o->mode = HIL_NODE_LOCKSTEP;
        } else {
            fprintf(stderr, "hil_plant: --mode must be realtime or lockstep, not '%s'\n", v);
            return RIG_EXIT_USAGE;
        }
        break;
    case OPT_LCM_URL:
        o->lcm_url = v;
        break;
    case OPT_NO_LCM:
        o->no_lcm = true;
        break;
    case OPT_STATS:
        o->stats_path = v;
        break;
    case OPT_NO_RT:
        o->rt = false;
        break;
    default:
        return parse_number_option(opt, v, o);
    }
    return 0;
}

static int parse_args(int argc, char **argv, options_t *o)
{
    memset(o, 0, sizeof *o);
    o->mode = HIL_NODE_LOCKSTEP;
    o->seed = 1;
    o->temp_degc = 30.0;
    o->lockstep_timeout_ms = 100.0;
    o->lost_after = -1;
    o->truth_every = 1;
    o->rt = true;
    o->wait_controller_s = 30.0;
    static const char *const usage[] = {USAGE, NULL};
    static const cli_options_t options = {.prog = PROG,
                                          .optstring = ":c:h",
                                          .longopts = LONG_OPTIONS,
                                          .usage = usage,
                                          .parse = parse_option};
    if (cli_parse_options(&options, argc, argv, o) != 0) {
        return -1;
    }
    if (o->channel == NULL || o->config == NULL || !o->have_mode) {
        fprintf(stderr, "hil_plant: -c/--channel, --config and --mode are required\n");
        return -1;
    }
    if (o->lost_after < 0) {
        o->lost_after = o->mode == HIL_NODE_LOCKSTEP ? 3 : 20;
    }
    return 0;
}

static int load_params(const char *config, const char *params_path, plant_params_t *p)
{
    char err[256] = "";
    if (plant_params_builtin(p, config) != 0) {
        fprintf(stderr, PROG ": --config %s: no such builtin config\n", config);
        return -1;
    }
    if (params_path != NULL && plant_params_load_file(p, params_path, err, sizeof err) != 0) {
        fprintf(stderr, PROG ": --params %s: %s\n", params_path, err);
        return -1;
    }
    if (plant_params_validate(p, err, sizeof err) != 0) {
        fprintf(stderr, PROG ": --config %s%s%s: %s\n", config, params_path ? " --params " : "",
                params_path ? params_path : "", err);
        return -1;
    }
    return 0;
}

/* Map the plant's spring index (-X, +X, -Y, +Y) to LCM order (+X, +Y, -X, -Y). */
static const int lcm_spring[4] = {PLANT_SPRING_POS_X, PLANT_SPRING_POS_Y, PLANT_SPRING_NEG_X,
                                  PLANT_SPRING_NEG_Y};

static void publish_truth(lcm_t *lcm, const hil_node_t *node, const plant_actuators_t *u)
{
    const plant_truth_t *t = plant_truth(&g_plant);
    rig_plant_truth_t m;
    memset(&m, 0, sizeof m);
    m.utime_us = rt_wall_us();
    m.tick = (int64_t)node->tick;
    m.t_s = t->t_s;
    m.theta_rad = t->theta_rad;
    m.omega_rad_s = t->omega_rad_s;
    m.omega_dot_rad_s2 = t->omega_dot_rad_s2;
    m.alpha_rad = t->q[0];
    m.beta_rad = t->q[1];
    m.x_m = t->q[2];
    m.y_m = t->q[3];
    m.alpha_dot_rad_s = t->qd[0];
    m.beta_dot_rad_s = t->qd[1];
    m.x_dot_m_s = t->qd[2];
    m.y_dot_m_s = t->qd[3];
    m.motor_voltage_V = t->motor_voltage_V;
    m.motor_current_A = t->motor_current_A;
    m.heater_duty_a = u->heater_duty_a;
    m.heater_duty_b = u->heater_duty_b;
    m.chamber_a_air_degc = t->chamber_air_degc[PLANT_CHAMBER_A];
    m.chamber_b_air_degc = t->chamber_air_degc[PLANT_CHAMBER_B];
    m.ambient_degc = t->ambient_degc;
    for (int i = 0; i < 4; i++) {
        m.spring_force_N[i] = t->spring_tension_N[lcm_spring[i]];
        m.spring_temp_degc[i] = t->spring_temp_degc[lcm_spring[i]];
    }
    m.magnet_temp_degc = t->magnet_temp_degc;
    m.contact = t->contact ? 1 : 0;
    m.contact_force_N = t->contact_force_N[0] + t->contact_force_N[1];
    m.lockstep_misses = (int64_t)node->cnt.misses;
    m.rx_rejected = (int64_t)hil_node_rejected(&node->cnt);
    m.fault_active = (int64_t)t->fault_active;
    (void)rig_plant_truth_t_publish(lcm, "PLANT_TRUTH", &m);
}

typedef struct {
    can_linux_t can;
    hil_node_t node;
    lcm_t *lcm;
    options_t opt;
    plant_actuators_t u;
    plant_sensors_t y;
    uint64_t overruns;
    uint64_t skipped_periods; /* deadlines skipped after overruns (not made up) */
    uint64_t tx_errors;       /* frames that could not be sent */
    int exit_code;
    bool was_lost;
    int64_t miss_late_us;    /* how late the wake-up that found the last miss came (lockstep: the
                                timed-out wait; real time: the period) [us] */
    int64_t motor_wait_us;   /* how long the last accepted command waited in the socket before
                                the node read it (kernel receive stamp to read) [us]; -1 unknown */
    uint32_t since_motor_us; /* at this tick's close: since the last accepted command [us] */
    uint32_t since_motor_prev_us; /* the same at the previous tick's close [us] */
    int64_t t_start_ns;
    int64_t first_answer_ns;
    uint64_t releases;         /* CMD_RELEASE applied */
    uint64_t release_rejected; /* CMD_RELEASE with a non-finite or too large tilt */
    double pending_release_rad;
    bool release_pending;
    uint64_t faults_injected;   /* PLANT_FAULT_CMD INJECT accepted */
    uint64_t faults_rejected;   /* PLANT_FAULT_CMD INJECT refused */
    uint64_t frames_fault_lost; /* frames not sent: bus_silent / bus_loss */
    uint64_t frames_babbled;    /* extra frames sent: bus_babble */
    int64_t fault_seq;          /* seq of the PLANT_FAULT records */
} run_t;

#define RELEASE_MAX_RAD (5.0 * PLANT_PI / 180.0)

static void on_host_cmd(const lcm_recv_buf_t *rbuf, const char *channel,
                        const rig_host_command_t *msg, void *user)
{
    (void)rbuf;
    (void)channel;
    run_t *r = user;
    if (msg->command != RIG_HOST_COMMAND_T_CMD_RELEASE) {
        return;
    }
    if (!isfinite(msg->release_alpha_rad) || fabs(msg->release_alpha_rad) > RELEASE_MAX_RAD) {
        r->release_rejected++;
        fprintf(stderr, "hil_plant: CMD_RELEASE rejected: alpha %g rad not within +/-5 deg\n",
                msg->release_alpha_rad);
        return;
    }
    r->pending_release_rad = msg->release_alpha_rad;
    r->release_pending = true;
}

/* One PLANT_FAULT record (ONSET, END, REJECTED). */
static void publish_fault(run_t *r, int8_t action, const char *spec, int slot, const char *kind,
                          int index, int64_t tick, double t_s)
{
    if (r->lcm == NULL) {
        return;
    }
    rig_plant_fault_t m;
    memset(&m, 0, sizeof m);
    m.utime_us = rt_wall_us();
    m.seq = r->fault_seq++;
    m.action = action;
    m.spec = (char *)spec;
    m.slot = slot;
    m.kind = (char *)kind;
    m.index = (int8_t)index;
    m.tick = tick;
    m.t_s = t_s;
    (void)rig_plant_fault_t_publish(r->lcm, "PLANT_FAULT", &m);
}

/* PLANT_FAULT_CMD: inject (the spec's start_s is plant time; none = the next tick) or clear.
 * Runs between two steps (poll_lcm). */
static void on_fault_cmd(const lcm_recv_buf_t *rbuf, const char *channel,
                         const rig_plant_fault_t *msg, void *user)
{
    (void)rbuf;
    (void)channel;
    run_t *r = user;
    char err[PLANT_ERR_MSG_SIZE] = "";
    const double t_now = (double)r->node.tick * 1e-3;
    if (msg->action == RIG_PLANT_FAULT_T_ACTION_CLEAR) {
        if (plant_fault_clear(&g_plant, msg->slot) != PLANT_OK) {
            fprintf(stderr, "hil_plant: fault clear: no fault in slot %d\n", (int)msg->slot);
        }
        return;
    }
    if (msg->action != RIG_PLANT_FAULT_T_ACTION_INJECT) {
        return; /* records (ours or another plant's) */
    }
    plant_fault_t f;
    int rc = plant_fault_parse(msg->spec, &f, err, sizeof err);
    if (rc == PLANT_OK) {
        rc = plant_fault_inject(&g_plant, &f, err, sizeof err);
    }
    if (rc < 0) {
        r->faults_rejected++;
        fprintf(stderr, "hil_plant: fault '%s' rejected at tick %u: %s\n", msg->spec, r->node.tick,
                err);
        publish_fault(r, RIG_PLANT_FAULT_T_ACTION_REJECTED, err, -1, "", -1, (int64_t)r->node.tick,
                      t_now);
        return;
    }
    r->faults_injected++;
}

/* Log and publish the onsets/ends of the last step. */
static void report_faults(run_t *r)
{
    plant_fault_event_t ev[8];
    size_t n;
    while ((n = plant_fault_events(&g_plant, ev, sizeof ev / sizeof ev[0])) > 0) {
        for (size_t i = 0; i < n; i++) {
            char spec[PLANT_FAULT_SPEC_SIZE] = "";
            (void)plant_fault_format(&g_plant.fault[ev[i].slot].f, spec, sizeof spec);
            const char *kind = plant_fault_kind_name(ev[i].kind);
            const int64_t tick = llround(ev[i].t_s * 1000.0);
            fprintf(stderr, "hil_plant: fault %s t_s=%.3f tick=%lld kind=%s index=%d slot=%d\n",
                    ev[i].onset ? "onset" : "end", ev[i].t_s, (long long)tick, kind, ev[i].index,
                    ev[i].slot);
            publish_fault(
                r, ev[i].onset ? RIG_PLANT_FAULT_T_ACTION_ONSET : RIG_PLANT_FAULT_T_ACTION_END,
                spec, ev[i].slot, kind, ev[i].index, tick, ev[i].t_s);
        }
    }
}

/* Handle waiting LCM messages without blocking; apply a release between two steps. */
static void poll_lcm(run_t *r)
{
    if (r->lcm == NULL) {
        return;
    }
    for (int guard = 0; guard < 100; guard++) {
        if (lcm_handle_timeout(r->lcm, 0) <= 0) {
            break;
        }
    }
    if (r->release_pending) {
        const double q[4] = {r->pending_release_rad, 0.0, 0.0, 0.0};
        const double qd[4] = {0.0, 0.0, 0.0, 0.0};
        plant_set_mech_state(&g_plant, q, qd);
        r->release_pending = false;
        r->releases++;
        fprintf(stderr, "hil_plant: release at tick %u: alpha %.4f deg\n", r->node.tick,
                r->pending_release_rad * 180.0 / PLANT_PI);
    }
}

/* Hand every waiting frame to the node (error frames are not asked for: none come). */
static int drain_rx(run_t *r)
{
    for (int guard = 0; guard < 100000; guard++) {
        can_linux_frame_t f;
        int got = can_linux_recv(&r->can, &f);
        if (got == 0 || got == -EINTR) {
            return 0;
        }
        if (got < 0) {
            return got;
        }
        const uint64_t accepted = r->node.cnt.accepted_motor;
        (void)hil_node_on_frame(&r->node, f.id & 0x7FFu, f.data, f.dlc, now_us32());
        if (r->node.cnt.accepted_motor != accepted) {
            r->motor_wait_us = f.rx_wall_ns > 0 ? rt_wall_us() - f.rx_wall_ns / 1000 : -1;
        }
    }
    return 0;
}

/* Send one frame; on a full tx queue wait for room (1 ms) and try again, TX_TRIES times in
 * all: the frames are the controller's sensors, worth a short wait. @retval 0 or -errno. */
static int send_frame(run_t *r, const hil_node_frame_t *fr)
{
    for (int attempt = 0; attempt < TX_TRIES; attempt++) {
        const int rc = can_linux_send(&r->can, fr->can_id, fr->data, 8u);
        if (rc == -EAGAIN || rc == -ENOBUFS) {
            (void)can_linux_wait_tx(&r->can, 1000);
        } else if (rc != -EINTR) {
            return rc;
        }
    }
    return -ENOBUFS;
}

/* The tick's frames through the bus faults of the plant (plant_fault_bus): a silent plant
 * sends nothing, frame loss drops frames (the plant's fault stream decides), a babbling plant
 * repeats its closing frame, a late or frozen clock changes the frames' Tick. */
static int send_tick(run_t *r)
{
    hil_node_frame_t frames[HIL_NODE_MAX_TX_FRAMES];
    plant_bus_fault_t bf;
    plant_fault_bus(&g_plant, &bf);
    r->node.clock_lag = bf.clock_lag;
    size_t n = hil_node_tx_frames(&r->node, &r->y, r->y.contact, frames, HIL_NODE_MAX_TX_FRAMES);
    const int babble = (n > 0 && !bf.silent) ? bf.babble_frames : 0;
    for (size_t i = 0; i < n + (size_t)babble; i++) {
        const hil_node_frame_t *fr = &frames[i < n ? i : n - 1];
        if (bf.silent || plant_fault_bus_drop(&g_plant, bf.loss_fraction)) {
            r->frames_fault_lost++;
            continue;
        }
        r->frames_babbled += i >= n;
        int rc = send_frame(r, fr);
        if (rc < 0) {
            r->tx_errors++;
        }
        if (rc == -ENETDOWN || rc == -ENXIO || rc == -ENODEV) {
            fprintf(stderr, "hil_plant: CAN interface %s went away: %s\n", r->opt.channel,
                    strerror(-rc));
            return rc;
        }
    }
    return 0;
}

static void report_lost_change(run_t *r)
{
    if (r->node.lost != r->was_lost) {
        int64_t w = rt_wall_us();
        if (r->node.lost) {
            /* what the node decided in its own clock (at this tick's close and the one
             * before), and what the machine added to it: the late wake-up that found the miss
             * and the time the last command waited unread */
            fprintf(stderr,
                    "hil_plant: controller lost at tick %u (wall %lld.%06lld): safe state, "
                    "motor 0 V, heaters off; %u us after the last accepted command (%u us at "
                    "the tick before), the wait that found the miss woke %lld us late, the "
                    "last command waited %lld us unread\n",
                    r->node.tick, (long long)(w / 1000000), (long long)(w % 1000000),
                    (unsigned)r->since_motor_us, (unsigned)r->since_motor_prev_us,
                    (long long)r->miss_late_us, (long long)r->motor_wait_us);
        } else {
            fprintf(stderr, "hil_plant: controller back at tick %u (wall %lld.%06lld)\n",
                    r->node.tick, (long long)(w / 1000000), (long long)(w % 1000000));
        }
        r->was_lost = r->node.lost;
    }
}

/* Close the current tick, step the plant, send the next tick's frames. */
static int advance(run_t *r)
{
    poll_lcm(r);
    const uint32_t now_us = now_us32();
    r->since_motor_prev_us = r->since_motor_us;
    r->since_motor_us = now_us - r->node.last_motor_us;
    (void)hil_node_end_tick(&r->node, now_us, &r->u);
    plant_set_heater_power(&g_plant, PLANT_CHAMBER_A, r->node.heater_power[0]);
    plant_set_heater_power(&g_plant, PLANT_CHAMBER_B, r->node.heater_power[1]);
    report_lost_change(r);
    int rc = plant_step_1ms(&g_plant, &r->u, &r->y);
    if (rc != 0) {
        fprintf(stderr, "hil_plant: plant step failed at tick %u: %s\n", r->node.tick,
                plant_last_error(&g_plant));
        return rc;
    }
    report_faults(r);
    rc = send_tick(r);
    if (rc != 0) {
        return rc;
    }
    if (r->lcm != NULL && (long)(r->node.tick % (uint32_t)r->opt.truth_every) == 0) {
        publish_truth(r->lcm, &r->node, &r->u);
    }
    return 0;
}

static bool done(const run_t *r)
{
    if (stop_signal_requested()) {
        return true;
    }
    return r->opt.duration_s > 0.0 && (double)r->node.tick >= r->opt.duration_s * 1000.0;
}

static int loop_realtime(run_t *r)
{
    int64_t next = rt_mono_ns() + PERIOD_NS;
    while (!done(r)) {
        struct timespec ts = {.tv_sec = (time_t)(next / 1000000000LL),
                              .tv_nsec = (long)(next % 1000000000LL)};
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR) {
            if (stop_signal_requested()) {
                return 0;
            }
        }
        int64_t wake = rt_mono_ns();
        rt_hist_add(&g_lat, (wake - next) / 1000);
        r->miss_late_us = (wake - next) / 1000; /* the period's wake-up decides a miss here */
        int rc = drain_rx(r);
        if (rc < 0) {
            fprintf(stderr, "hil_plant: CAN receive failed: %s\n", strerror(-rc));
            return rc;
        }
        rc = advance(r);
        if (rc != 0) {
            return rc;
        }
        next += PERIOD_NS;
        int64_t now = rt_mono_ns();
        if (now > next) {
            /* Overrun: this period's work ended after the next deadline. Skip the missed
             * deadlines instead of bursting to catch up; simulated time then lags. */
            r->overruns++;
            const int64_t skip = (now - next) / PERIOD_NS + 1;
            r->skipped_periods += (uint64_t)skip;
            next += skip * PERIOD_NS;
        }
    }
    return 0;
}

static int loop_lockstep(run_t *r)
{
    const int64_t timeout_ns = (int64_t)(r->opt.lockstep_timeout_ms * 1e6);
    while (!done(r)) {
        int64_t sent = rt_mono_ns();
        int64_t deadline = sent + timeout_ns;
        for (;;) {
            int rc = drain_rx(r);
            if (rc < 0) {
                fprintf(stderr, "hil_plant: CAN receive failed: %s\n", strerror(-rc));
                return rc;
            }
            if (r->node.motor_this_tick || stop_signal_requested()) {
                break;
            }
            int64_t now = rt_mono_ns();
            if (now >= deadline) {
                r->miss_late_us = (now - deadline) / 1000;
                break;
            }
            rc = can_linux_wait(&r->can, (deadline - now) / 1000);
            if (rc < 0 && rc != -EINTR) {
                fprintf(stderr, "hil_plant: CAN wait failed: %s\n", strerror(-rc));
                return rc;
            }
        }
        if (stop_signal_requested()) {
            break;
        }
        if (!r->node.heard_controller) {
            /* The controller has not answered yet: send this tick again, count nothing. */
            double waited_s = (double)(rt_mono_ns() - r->t_start_ns) * 1e-9;
            if (r->opt.wait_controller_s > 0.0 && waited_s > r->opt.wait_controller_s) {
                fprintf(stderr, "hil_plant: no controller answered on %s within %.0f s\n",
                        r->opt.channel, r->opt.wait_controller_s);
                return -ETIMEDOUT;
            }
            int rc = send_tick(r);
            if (rc != 0) {
                return rc;
            }
            continue;
        }
        if (r->node.motor_this_tick) {
            if (r->first_answer_ns == 0) {
                r->first_answer_ns = rt_mono_ns();
            }
            rt_hist_add(&g_lat, (rt_mono_ns() - sent) / 1000);
        }
        int rc = advance(r);
        if (rc != 0) {
            return rc;
        }
    }
    return 0;
}

static void write_stats(const run_t *r, double wall_s)
{
    const hil_node_counters_t *c = &r->node.cnt;
    double sim_s = (double)r->node.tick * 1e-3;
    FILE *f = r->opt.stats_path != NULL ? fopen(r->opt.stats_path, "w") : NULL;
    if (r->opt.stats_path != NULL && f == NULL) {
        fprintf(stderr, "hil_plant: cannot write %s: %s\n", r->opt.stats_path, strerror(errno));
    }
    FILE *outs[2] = {stderr, f};
    for (int k = 0; k < 2; k++) {
        FILE *o = outs[k];
        if (o == NULL) {
            continue;
        }
        fprintf(o,
                "{\"mode\": \"%s\", \"ticks\": %u, \"sim_s\": %.3f, \"wall_s\": %.3f, "
                "\"sim_per_wall\": %.4f,\n"
                " \"latency_kind\": \"%s\", \"latency_us\": {\"n\": %llu, \"p50\": %lld, "
                "\"p99\": %lld, \"max\": %lld, \"mean\": %.1f},\n"
                " \"overruns\": %llu, \"overruns_skipped\": %llu, \"misses\": %llu, "
                "\"lost_events\": %llu, "
                "\"safe_ticks\": %llu,\n"
                " \"rx_frames\": %llu, \"accepted_motor\": %llu, \"accepted_heater\": %llu, "
                "\"accepted_status\": %llu,\n"
                " \"rej_dlc\": %llu, \"rej_crc\": %llu, \"rej_repeat\": %llu, "
                "\"rej_unknown\": %llu, \"rej_range\": %llu, \"rej_past\": %llu, "
                "\"rej_future\": %llu, \"seq_skipped\": %llu,\n"
                " \"rxq_drops\": %u, \"rcvbuf_bytes\": %d, \"tx_errors\": %llu, "
                "\"releases\": %llu, \"release_rejected\": %llu,\n"
                " \"faults_injected\": %llu, \"faults_rejected\": %llu, "
                "\"frames_fault_lost\": %llu, \"frames_babbled\": %llu, \"exit_code\": %d}\n",
                r->opt.mode == HIL_NODE_REALTIME ? "realtime" : "lockstep", r->node.tick, sim_s,
                wall_s, wall_s > 0.0 ? sim_s / wall_s : 0.0,
                r->opt.mode == HIL_NODE_REALTIME ? "wakeup_lateness" : "sensor_to_command",
                (unsigned long long)g_lat.n, (long long)rt_hist_pct(&g_lat, 0.5),
                (long long)rt_hist_pct(&g_lat, 0.99), (long long)g_lat.max_us, rt_hist_mean(&g_lat),
                (unsigned long long)r->overruns, (unsigned long long)r->skipped_periods,
                (unsigned long long)c->misses, (unsigned long long)c->lost_events,
                (unsigned long long)c->safe_ticks, (unsigned long long)c->rx_frames,
                (unsigned long long)c->accepted_motor, (unsigned long long)c->accepted_heater,
                (unsigned long long)c->accepted_status, (unsigned long long)c->rej_dlc,
                (unsigned long long)c->rej_crc, (unsigned long long)c->rej_repeat,
                (unsigned long long)c->rej_unknown, (unsigned long long)c->rej_range,
                (unsigned long long)c->rej_past, (unsigned long long)c->rej_future,
                (unsigned long long)c->seq_skipped, r->can.rxq_drops, r->can.rcvbuf_bytes,
                (unsigned long long)r->tx_errors, (unsigned long long)r->releases,
                (unsigned long long)r->release_rejected, (unsigned long long)r->faults_injected,
                (unsigned long long)r->faults_rejected, (unsigned long long)r->frames_fault_lost,
                (unsigned long long)r->frames_babbled, r->exit_code);
    }
    if (f != NULL) {
        fclose(f);
    }
}

int main(int argc, char **argv)
{
    static run_t r;
    if (parse_args(argc, argv, &r.opt) != 0) {
        return RIG_EXIT_USAGE;
    }
    plant_params_t params;
    if (load_params(r.opt.config, r.opt.params_path, &params) != 0) {
        return RIG_EXIT_USAGE;
    }
    plant_init(&g_plant, &params, r.opt.temp_degc, r.opt.seed);
    if (plant_last_error(&g_plant)[0] != '\0') {
        fprintf(stderr, "hil_plant: plant init: %s\n", plant_last_error(&g_plant));
        return RIG_EXIT_USAGE;
    }
    hil_node_cfg_t cfg = {.mode = r.opt.mode,
                          .lost_after_misses = (uint32_t)r.opt.lost_after,
                          .lost_after_us = (uint32_t)(r.opt.lost_after_ms * 1000.0)};
    if (hil_node_init(&r.node, &cfg) != 0) {
        fprintf(stderr, "hil_plant: bad node configuration\n");
        return RIG_EXIT_USAGE;
    }
    /* exact 11-bit IDs; no error frames (the node has no use for bus states) */
    static const can_linux_filter_t filters[] = {{RIGCAN_CTRL_MOTOR_FRAME_ID, 0x7FFu},
                                                 {RIGCAN_CTRL_HEATER_FRAME_ID, 0x7FFu},
                                                 {RIGCAN_CTRL_STATUS_FRAME_ID, 0x7FFu}};
    int rc = can_linux_open(&r.can, r.opt.channel, filters, sizeof filters / sizeof filters[0],
                            RCVBUF, 0u);
    if (rc != 0) {
        fprintf(stderr, "hil_plant: cannot open CAN interface '%s': %s\n", r.opt.channel,
                strerror(-rc));
        return RIG_EXIT_RUNTIME; /* README.md: the CAN interface is unusable */
    }
    if (r.can.rcvbuf_bytes < RCVBUF) {
        fprintf(stderr,
                "hil_plant: warning: CAN receive buffer %d B < %d B asked "
                "(raise net.core.rmem_max)\n",
                r.can.rcvbuf_bytes, RCVBUF);
    }
    if (!r.opt.no_lcm) {
        r.lcm = lcm_create(r.opt.lcm_url);
        if (r.lcm == NULL) {
            fprintf(stderr, "hil_plant: cannot create LCM (%s); --no-lcm to run without\n",
                    r.opt.lcm_url != NULL ? r.opt.lcm_url : "default URL");
            can_linux_close(&r.can);
            return RIG_EXIT_USAGE;
        }
        rig_host_command_t_subscription_t *sub =
            rig_host_command_t_subscribe(r.lcm, "HOST_CMD", on_host_cmd, &r);
        if (sub == NULL || rig_host_command_t_subscription_set_queue_capacity(sub, 1000) != 0) {
            fprintf(stderr, "hil_plant: cannot subscribe to HOST_CMD on LCM\n");
            lcm_destroy(r.lcm);
            can_linux_close(&r.can);
            return RIG_EXIT_USAGE;
        }
        rig_plant_fault_t_subscription_t *fsub =
            rig_plant_fault_t_subscribe(r.lcm, "PLANT_FAULT_CMD", on_fault_cmd, &r);
        if (fsub == NULL || rig_plant_fault_t_subscription_set_queue_capacity(fsub, 100) != 0) {
            fprintf(stderr, "hil_plant: cannot subscribe to PLANT_FAULT_CMD on LCM\n");
            lcm_destroy(r.lcm);
            can_linux_close(&r.can);
            return RIG_EXIT_USAGE;
        }
    }
    stop_signal_install();
    if (r.opt.rt) {
        (void)rt_setup_realtime("hil_plant", 50);
    }

    /* Tick 0: sample the initial state with zero actuators and send it. */
    memset(&r.u, 0, sizeof r.u);
    rc = plant_step_1ms(&g_plant, &r.u, &r.y);
    if (rc == 0) {
        rc = send_tick(&r);
    }
    if (rc == 0 && r.lcm != NULL) {
        publish_truth(r.lcm, &r.node, &r.u);
    }
    r.t_start_ns = rt_mono_ns();
    if (rc == 0) {
        rc = r.opt.mode == HIL_NODE_REALTIME ? loop_realtime(&r) : loop_lockstep(&r);
    }
    int64_t t_from = r.opt.mode == HIL_NODE_LOCKSTEP && r.first_answer_ns != 0 ? r.first_answer_ns
                                                                               : r.t_start_ns;
    double wall_s = (double)(rt_mono_ns() - t_from) * 1e-9;
    r.exit_code = rc == 0 ? RIG_EXIT_OK : RIG_EXIT_RUNTIME;
    write_stats(&r, wall_s);
    if (r.lcm != NULL) {
        lcm_destroy(r.lcm);
    }
    can_linux_close(&r.can);
    return r.exit_code;
}
