/*
 * rig_sil: software-in-the-loop run of the controller firmware against the plant library, in
 * one process and without CAN. The plant (hil_plant) and the controller node (rig_node: the
 * same code rig_ctrl runs) exchange the frames of firmware/rig.dbc through memory, packed and
 * checked exactly as on the bus, in lockstep: plant step k -> sensor frames of tick k ->
 * controller step -> actuator frames for tick k -> plant step k+1. Many times faster than
 * real time; the same seed and scenario give the same bits. --schedule sends a chamber set-point
 * schedule (the host planner's tables) as HOST_SCHED_ENTRY/COMMIT frames.
 */
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cli_args.h"
#include "hil_plant/plant.h"
#include "hil_plant/plant_csv.h"
#include "rig_bounds.h"
#include "rig_node.h"
#include "sched_csv.h"

static const char USAGE[] =
    "usage: rig_sil [options] [--at T:EVENT ...]\n"
    "\n"
    "Runs the controller firmware (rig_node + core) against the plant model in lockstep at\n"
    "1 kHz, frames packed/validated as on CAN, and writes the plant runner's CSV columns plus\n"
    "controller columns.\n"
    "\n"
    "plant\n"
    "  --config steel|sma       builtin plant parameters (default sma)\n"
    "  --params FILE            plant config file on top\n"
    "  --set FIELD=VALUE        override one plant parameter (repeatable)\n"
    "  --temp-degc T            initial temperature of air, springs, magnets, -20..120 degC\n"
    "                           (default 25)\n"
    "  --seed N                 plant noise seed, 0..2^64-1 (default 1)\n"
    "  --ambient-drift A:P      ambient = T_amb + A sin(2 pi t / P) (|A| <= 20 K,\n"
    "                           P 0.001..86400 s)\n"
    "  --fault SPEC             inject a plant fault (repeatable, at most 16):\n"
    "                           KIND[,key=value..] with start_s, duration_s, period_s, duty,\n"
    "                           e.g. encoder_stuck,start_s=3 (hil_plant/README.md lists the\n"
    "                           kinds). Bus kinds act on the plant's frames here: bus_silent\n"
    "                           and bus_loss drop them, bus_babble repeats the last\n"
    "                           PLANT_ENC_PROBE frame, clock_late/clock_frozen change their\n"
    "                           Tick. A tick whose closing frame is lost is stepped by the\n"
    "                           controller's own 1 ms clock. Onsets/ends go to stderr\n"
    "controller\n"
    "  --fault-mask HEX         faults that stop the rig, 0..0xffffffff (default: all; others\n"
    "                           = warnings)\n"
    "  --chamber-rate-up-k-s R  calibration: fastest rise of the chamber reference [K/s]\n"
    "                           (default 2; for experiments, e.g. with schedules)\n"
    "  --chamber-fast-tau-s S   calibration: time constant of the fast reference shaping\n"
    "                           of scheduled chambers [s] (default 1)\n"
    "  --chamber-fast-headroom U:D  calibration: fractions 0.000001..1 of the spare heater power\n"
    "                           (up) and of free cooling (down) it may use (default 0.8:1)\n"
    "  --schedule CSV           the ramp table of a chamber set-point schedule, the CSV\n"
    "                           rig_host.schedule_planner writes (schedule.csv: header\n"
    "                           speed_hz,setpoint_degc, <= 16 rows, 0..50 Hz, 20..100 degC,\n"
    "                           firmware/sil/sched_csv.h). Sent from t = 1 ms as\n"
    "                           HOST_SCHED_ENTRY/COMMIT frames 20 ms apart, then ON for both\n"
    "                           chambers (the firmware validates it; see firmware/README.md)\n"
    "  --steady-schedule CSV    the steady table from a CSV (steady_schedule.csv)\n"
    "events (times T in s, 0..--duration-s, applied before the step at that time; repeatable,\n"
    "any order, at most 64; values in the DBC ranges of HOST_CMD / HOST_SETPOINT)\n"
    "  --at T:run:F:R           RUN to F Hz (0..24) at R Hz/s (0.001..10)\n"
    "  --at T:speed:F:R         new target, same ranges\n"
    "  --at T:hold  --at T:stop  --at T:clear  --at T:estop (pressed for 0.1 s)\n"
    "  --at T:host-silent  --at T:host-back   the simulated host stops / resumes its\n"
    "                           HOST_HEARTBEAT (10 Hz from t = 1 ms on, Session = seed + 1)\n"
    "  --at T:host-restart      the host restarts: a new Session, its counters from 0\n"
    "  --at T:host-second       a second host (a forger) starts its own HOST_HEARTBEAT,\n"
    "                           another Session, 10 Hz, 50 ms after the host's\n"
    "  --at T:chambers:TA:TB    both chamber loops on at TA, TB degC (20..85)\n"
    "  --at T:chambers-off      both chamber loops off\n"
    "  --at T:ambient:TAMB      plant ambient temperature steps to TAMB degC (-20..60)\n"
    "  --at T:schedule-on  --at T:schedule-off  --at T:schedule-clear   schedule control\n";
/* The rest of --help (one literal of at most 4095 characters each, C99's limit). */
static const char USAGE_OUTPUT[] =
    "output\n"
    "  --duration-s D           simulated time, 0.001..86400 s (default 10)\n"
    "  --rate-hz R              CSV rows per second, divides 1000 (default 100)\n"
    "  --out PATH               CSV file, '-' = stdout (default '-')\n"
    "  --result PATH            the verdict as JSON: ticks, state, faults, rx/tick errors,\n"
    "                           schedule tables committed/rejected/entry errors\n"
    "  --help\n"
    "\n"
    "Extra CSV columns (each named in firmware/README.md): the controller's state, faults,\n"
    "warnings, speeds, voltages, duties, set-points and references, thermocouples,\n"
    "vibration, rx errors, schedule status, and its guards' current, back-EMF speed, I2T\n"
    "state, heater residuals and heater-power enables.\n"
    "Exit status (README.md): 0 ok, 2 bad arguments or input file, 3 simulation error or a\n"
    "write that failed.\n";

#define MAX_EVENTS 64
#define MAX_SETS   64

typedef enum {
    EV_RUN,
    EV_SPEED,
    EV_HOLD,
    EV_STOP,
    EV_CLEAR,
    EV_ESTOP,
    EV_CHAMBERS,
    EV_CHAMBERS_OFF,
    EV_AMBIENT,
    EV_SCHED_ON,
    EV_SCHED_OFF,
    EV_SCHED_CLEAR,
    EV_HOST_SILENT,
    EV_HOST_BACK,
    EV_HOST_RESTART,
    EV_HOST_SECOND
} ev_kind_t;

typedef struct {
    long tick;
    double t_s; /* [s] as given */
    ev_kind_t kind;
    double a, b;
} event_t;

typedef struct {
    const char *config;
    const char *params_file;
    const char *sets[MAX_SETS];
    int n_sets;
    double temp_c;
    uint64_t seed;
    double drift_amp, drift_period;
    unsigned long fault_mask;
    event_t ev[MAX_EVENTS];
    int n_ev;
    double duration_s;
    double rate_hz;
    const char *out;
    const char *result;
    const char *schedule;
    const char *steady_schedule;
    double rate_up;
    double fast_tau;
    double fast_up, fast_dn;
    plant_fault_t faults[PLANT_MAX_FAULTS];
    int n_faults;
} args_t;

static const char PROG[] = "rig_sil";

static int bad(const char *what, const char *v)
{
    fprintf(stderr, "%s: %s: '%s' (see rig_sil --help)\n", PROG, what, v ? v : "(missing)");
    return RIG_EXIT_USAGE;
}

/* Argument ranges (closed; --help lists them). Host-command values are the DBC's ranges of
 * HOST_CMD / HOST_SETPOINT (firmware/rig.dbc). */
#define TEMP_MIN_DEGC    -20.0   /* [degC] initial temperature */
#define TEMP_MAX_DEGC    120.0   /* [degC] */
#define AMBIENT_MIN_DEGC -20.0   /* [degC] ambient event */
#define AMBIENT_MAX_DEGC 60.0    /* [degC] */
#define DRIFT_MAX_K      20.0    /* [K] |ambient drift amplitude| */
#define DURATION_MAX_S   86400.0 /* [s] simulated time */
/* The host-command ranges are the DBC's (rig_bounds.h, generated). */
#define CMD_SPEED_MAX_HZ  ((double)RIG_HOST_CMD_TARGET_SPEED_MAX) /* [Hz] */
#define CMD_RAMP_MIN_HZ_S ((double)RIG_HOST_CMD_RAMP_RATE_RES)    /* [Hz/s] (0 is refused) */
#define CMD_RAMP_MAX_HZ_S ((double)RIG_HOST_CMD_RAMP_RATE_MAX)    /* [Hz/s] */
#define CMD_TREF_MIN_DEGC ((double)RIG_HOST_SETPOINT_TREF_A_MIN)  /* [degC] */
#define CMD_TREF_MAX_DEGC ((double)RIG_HOST_SETPOINT_TREF_A_MAX)  /* [degC] */

/* Parse "T:kind[:a[:b]]"; the time is checked against --duration-s after all options. */
static int parse_event(const char *s, event_t *e)
{
    static const cli_field_t RUN[2] = {{"F", 0.0, CMD_SPEED_MAX_HZ, "Hz"},
                                       {"R", CMD_RAMP_MIN_HZ_S, CMD_RAMP_MAX_HZ_S, "Hz/s"}};
    static const cli_field_t CHAMBERS[2] = {{"TA", CMD_TREF_MIN_DEGC, CMD_TREF_MAX_DEGC, "degC"},
                                            {"TB", CMD_TREF_MIN_DEGC, CMD_TREF_MAX_DEGC, "degC"}};
    static const cli_field_t AMBIENT[1] = {{"TAMB", AMBIENT_MIN_DEGC, AMBIENT_MAX_DEGC, "degC"}};
    static const struct {
        const char *name;
        ev_kind_t kind;
        size_t nargs;
        const cli_field_t *fields;
    } kinds[] = {{"run", EV_RUN, 2, RUN},
                 {"speed", EV_SPEED, 2, RUN},
                 {"hold", EV_HOLD, 0, NULL},
                 {"stop", EV_STOP, 0, NULL},
                 {"clear", EV_CLEAR, 0, NULL},
                 {"estop", EV_ESTOP, 0, NULL},
                 {"chambers", EV_CHAMBERS, 2, CHAMBERS},
                 {"chambers-off", EV_CHAMBERS_OFF, 0, NULL},
                 {"ambient", EV_AMBIENT, 1, AMBIENT},
                 {"schedule-on", EV_SCHED_ON, 0, NULL},
                 {"schedule-off", EV_SCHED_OFF, 0, NULL},
                 {"schedule-clear", EV_SCHED_CLEAR, 0, NULL},
                 {"host-silent", EV_HOST_SILENT, 0, NULL},
                 {"host-back", EV_HOST_BACK, 0, NULL},
                 {"host-restart", EV_HOST_RESTART, 0, NULL},
                 {"host-second", EV_HOST_SECOND, 0, NULL}};
    char buf[128];
    if (strlen(s) >= sizeof buf) {
        return bad("--at: too long", s);
    }
    strcpy(buf, s);
    char *kind = strchr(buf, ':');
    if (kind == NULL) {
        return bad("--at needs T:EVENT[:ARGS]", s);
    }
    *kind++ = '\0';
    char *args = strchr(kind, ':');
    if (args != NULL) {
        *args++ = '\0';
    }
    double t = 0.0;
    if (cli_parse_double(buf, 0.0, DURATION_MAX_S, &t) != 0) {
        fprintf(stderr, "%s: --at: '%s': time '%s' is not a number in [0, %g] s\n", PROG, s, buf,
                DURATION_MAX_S);
        return RIG_EXIT_USAGE;
    }
    e->t_s = t;
    e->tick = lround(t * 1000.0);
    e->a = e->b = 0.0;
    for (size_t i = 0; i < sizeof kinds / sizeof kinds[0]; ++i) {
        if (strcmp(kind, kinds[i].name) != 0) {
            continue;
        }
        e->kind = kinds[i].kind;
        if (kinds[i].nargs == 0) {
            return args == NULL ? 0 : bad("--at: this event takes no arguments", s);
        }
        double v[2] = {0.0, 0.0};
        char opt[160];
        snprintf(opt, sizeof opt, "--at %s", s);
        if (args == NULL || cli_tuple(PROG, opt, args, ':', kinds[i].nargs, kinds[i].fields, v)) {
            if (args == NULL) {
                return bad("--at: missing event arguments", s);
            }
            return RIG_EXIT_USAGE;
        }
        e->a = v[0];
        e->b = v[1];
        return 0;
    }
    return bad("--at: unknown event (see --help)", s);
}

enum {
    OPT_CONFIG = 256,
    OPT_PARAMS,
    OPT_SET,
    OPT_TEMP,
    OPT_SEED,
    OPT_DRIFT,
    OPT_FAULT_MASK,
    OPT_AT,
    OPT_DURATION,
    OPT_RATE,
    OPT_OUT,
    OPT_RESULT,
    OPT_RATE_UP,
    OPT_FAST_TAU,
    OPT_FAST_HEADROOM,
    OPT_SCHEDULE,
    OPT_STEADY,
    OPT_FAULT
};

static const struct option LONG_OPTS[] = {
    {"config", required_argument, NULL, OPT_CONFIG},
    {"params", required_argument, NULL, OPT_PARAMS},
    {"set", required_argument, NULL, OPT_SET},
    {"temp-degc", required_argument, NULL, OPT_TEMP},
    {"seed", required_argument, NULL, OPT_SEED},
    {"ambient-drift", required_argument, NULL, OPT_DRIFT},
    {"fault-mask", required_argument, NULL, OPT_FAULT_MASK},
    {"at", required_argument, NULL, OPT_AT},
    {"duration-s", required_argument, NULL, OPT_DURATION},
    {"rate-hz", required_argument, NULL, OPT_RATE},
    {"out", required_argument, NULL, OPT_OUT},
    {"result", required_argument, NULL, OPT_RESULT},
    {"chamber-rate-up-k-s", required_argument, NULL, OPT_RATE_UP},
    {"chamber-fast-tau-s", required_argument, NULL, OPT_FAST_TAU},
    {"chamber-fast-headroom", required_argument, NULL, OPT_FAST_HEADROOM},
    {"schedule", required_argument, NULL, OPT_SCHEDULE},
    {"steady-schedule", required_argument, NULL, OPT_STEADY},
    {"fault", required_argument, NULL, OPT_FAULT},
    {"help", no_argument, NULL, 'h'},
    {"temp-c", optional_argument, NULL, CLI_OPT_RENAMED},
    {"chamber-rate-up", optional_argument, NULL, CLI_OPT_RENAMED},
    {"chamber-fast-tau", optional_argument, NULL, CLI_OPT_RENAMED},
    {NULL, 0, NULL, 0},
};

static const cli_renamed_t RENAMED[] = {
    {"temp-c", "temp-degc"},
    {"chamber-rate-up", "chamber-rate-up-k-s"},
    {"chamber-fast-tau", "chamber-fast-tau-s"},
};

static int parse_option(int opt, const char *v, void *user)
{
    args_t *a = user;
    static const cli_field_t DRIFT[2] = {{"A", -DRIFT_MAX_K, DRIFT_MAX_K, "K"},
                                         {"P", 1e-3, DURATION_MAX_S, "s"}};
    static const cli_field_t HEADROOM[2] = {{"U", 1e-6, 1.0, ""}, {"D", 1e-6, 1.0, ""}};
    double d2[2] = {0.0, 0.0};
    uint64_t u = 0;
    int rc = 0;
    switch (opt) {
    case OPT_CONFIG:
        if (strcmp(v, "steel") != 0 && strcmp(v, "sma") != 0) {
            return bad("--config must be steel or sma", v);
        }
        a->config = v;
        break;
    case OPT_PARAMS:
        a->params_file = v;
        break;
    case OPT_SET:
        if (a->n_sets >= MAX_SETS || strchr(v, '=') == NULL) {
            return bad("--set needs FIELD=VALUE (at most 64)", v);
        }
        a->sets[a->n_sets++] = v;
        break;
    case OPT_TEMP:
        rc = cli_double(PROG, "--temp-degc", v, TEMP_MIN_DEGC, TEMP_MAX_DEGC, "degC", &a->temp_c);
        break;
    case OPT_SEED:
        rc = cli_u64(PROG, "--seed", v, 0, UINT64_MAX, &u);
        a->seed = u;
        break;
    case OPT_DRIFT:
        rc = cli_tuple(PROG, "--ambient-drift", v, ':', 2, DRIFT, d2);
        a->drift_amp = d2[0];
        a->drift_period = d2[1];
        break;
    case OPT_FAULT_MASK: {
        char *end = NULL;
        errno = 0;
        const unsigned long long m = strtoull(v, &end, 16);
        if (v[0] == '\0' || v[0] == '-' || *end != '\0' || errno != 0 || m > 0xFFFFFFFFu) {
            return bad("--fault-mask is not a hexadecimal mask in 0..0xffffffff", v);
        }
        a->fault_mask = (unsigned long)m;
        break;
    }
    case OPT_AT:
        if (a->n_ev >= MAX_EVENTS) {
            return bad("--at: more than 64 events", v);
        }
        if (parse_event(v, &a->ev[a->n_ev]) != 0) {
            return RIG_EXIT_USAGE;
        }
        ++a->n_ev;
        break;
    case OPT_DURATION:
        rc = cli_double(PROG, "--duration-s", v, 1e-3, DURATION_MAX_S, "s", &a->duration_s);
        break;
    case OPT_RATE:
        rc = cli_double(PROG, "--rate-hz", v, 1e-3, 1000.0, "Hz", &a->rate_hz);
        if (rc == 0 && fabs(1000.0 / a->rate_hz - round(1000.0 / a->rate_hz)) > 1e-9) {
            return bad("--rate-hz must divide 1000", v);
        }
        break;
    case OPT_OUT:
        a->out = v;
        break;
    case OPT_RESULT:
        a->result = v;
        break;
    case OPT_RATE_UP:
        rc = cli_double(PROG, "--chamber-rate-up-k-s", v, 1e-3, 100.0, "K/s", &a->rate_up);
        break;
    case OPT_FAST_TAU:
        rc = cli_double(PROG, "--chamber-fast-tau-s", v, 1e-3, 100.0, "s", &a->fast_tau);
        break;
    case OPT_FAST_HEADROOM:
        rc = cli_tuple(PROG, "--chamber-fast-headroom", v, ':', 2, HEADROOM, d2);
        a->fast_up = d2[0];
        a->fast_dn = d2[1];
        break;
    case OPT_SCHEDULE:
        a->schedule = v;
        break;
    case OPT_STEADY:
        a->steady_schedule = v;
        break;
    case OPT_FAULT: {
        char err[PLANT_ERR_MSG_SIZE];
        if (a->n_faults >= PLANT_MAX_FAULTS) {
            return bad("--fault: at most 16 faults", v);
        }
        if (plant_fault_parse(v, &a->faults[a->n_faults], err, sizeof err) != PLANT_OK) {
            fprintf(stderr, "rig_sil: --fault '%s': %s\n", v, err);
            return RIG_EXIT_USAGE;
        }
        ++a->n_faults;
        break;
    }
    default:
        return RIG_EXIT_USAGE;
    }
    return rc == 0 ? 0 : RIG_EXIT_USAGE;
}

static int parse_args(int argc, char **argv, args_t *a)
{
    *a = (args_t){.config = "sma",
                  .temp_c = 25.0,
                  .seed = 1,
                  .fault_mask = CTRL_F_ALL,
                  .duration_s = 10.0,
                  .rate_hz = 100.0,
                  .out = "-"};
    static const char *const usage[] = {USAGE, USAGE_OUTPUT, NULL};
    static const cli_options_t options = {.prog = PROG,
                                          .optstring = ":h",
                                          .longopts = LONG_OPTS,
                                          .usage = usage,
                                          .renamed = RENAMED,
                                          .n_renamed = sizeof RENAMED / sizeof RENAMED[0],
                                          .parse = parse_option};
    const int rc = cli_parse_options(&options, argc, argv, a);
    if (rc != 0) {
        return rc;
    }
    for (int i = 0; i < a->n_ev; ++i) {
        if (a->ev[i].tick > lround(a->duration_s * 1000.0)) {
            fprintf(stderr, "%s: --at: event at %g s is after --duration-s %g (it never fires)\n",
                    PROG, a->ev[i].t_s, a->duration_s);
            return RIG_EXIT_USAGE;
        }
    }
    return 0;
}

/* ---- schedule files (rig_host.schedule_planner's CSV tables, sched_csv.h) ---- */

static int load_table(const char *opt, const char *path, sched_table_t *t)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        fprintf(stderr, "%s: %s %s: %s\n", PROG, opt, path, strerror(errno));
        return RIG_EXIT_USAGE;
    }
    static char text[SCHED_CSV_MAX_BYTES + 1];
    const size_t len = fread(text, 1, sizeof text, f);
    const int read_error = ferror(f);
    fclose(f);
    char err[200];
    int rc = -EIO;
    if (read_error) {
        snprintf(err, sizeof err, "read error");
    } else {
        rc = sched_csv_parse(text, len, t, err, sizeof err);
    }
    if (rc != 0) {
        fprintf(stderr, "%s: %s %s: %s\n", PROG, opt, path, err);
        return RIG_EXIT_USAGE;
    }
    return 0;
}

/* Load --schedule (the ramp table) and --steady-schedule (the steady table). */
static int load_schedules(const args_t *a, sched_table_t *ramp, sched_table_t *steady)
{
    *ramp = (sched_table_t){0};
    *steady = (sched_table_t){0};
    if (a->schedule != NULL) {
        const int rc = load_table("--schedule", a->schedule, ramp);
        if (rc != 0) {
            return rc;
        }
    }
    if (a->steady_schedule != NULL) {
        return load_table("--steady-schedule", a->steady_schedule, steady);
    }
    return 0;
}

/* ---- the simulated bus: the controller's transmit hook decodes into plant actuators ---- */

typedef struct {
    rig_e2e_rx_t rx; /* the plant side's receiver */
    plant_actuators_t act;
    bool drive_enable;
    bool heater_power[2]; /* PowerEnableA/B of the last CTRL_HEATER (plant_set_heater_power) */
    long motor_frames;
    long tick_errors;
    uint16_t expect_tick;
    uint32_t decode_errors;
} sil_bus_t;

static const rig_e2e_rx_spec_t PLANT_RX[] = {
    {RIG_ID_CTRL_MOTOR, 0u},        {RIG_ID_CTRL_HEATER, 0u},        {RIG_ID_CTRL_STATUS, 0u},
    {RIG_ID_CTRL_TELEM_SPEED, 0u},  {RIG_ID_CTRL_TELEM_CHAMBER, 0u}, {RIG_ID_CTRL_TELEM_VIB, 0u},
    {RIG_ID_CTRL_TELEM_TIMING, 0u}, {RIG_ID_CTRL_TELEM_RXERR, 0u},   {RIG_ID_CTRL_TELEM_SCHED, 0u},
};

static int bus_tx(void *user, uint32_t id, const uint8_t *data, uint8_t dlc)
{
    sil_bus_t *b = user;
    if (rig_e2e_rx_accept(&b->rx, id, data, dlc, 0u) < 0) {
        return -1;
    }
    if (id == RIG_ID_CTRL_MOTOR) {
        rig_motor_t m;
        if (rig_unpack_motor(data, &m) != 0) {
            ++b->decode_errors;
            return 0;
        }
        b->drive_enable = m.drive_enable;
        b->act.motor_voltage_V = m.drive_enable ? (double)m.motor_voltage_V : 0.0;
        if (m.tick != b->expect_tick) {
            ++b->tick_errors;
        }
        ++b->motor_frames;
    } else if (id == RIG_ID_CTRL_HEATER) {
        rig_heater_t h;
        if (rig_unpack_heater(data, &h) != 0) {
            ++b->decode_errors;
            return 0;
        }
        b->act.heater_duty_a = (double)h.duty_a;
        b->act.heater_duty_b = (double)h.duty_b;
        b->heater_power[0] = h.power_enable_a;
        b->heater_power[1] = h.power_enable_b;
    }
    return 0;
}

/* One plant frame to the controller through the bus faults of the period: a silent plant
 * sends nothing, frame loss drops it (the plant's fault stream decides, deterministically).
 * Returns rig_node_rx's result, or 0 for a frame that never arrived. */
static int plant_frame(rig_node_t *n, plant_t *pl, const plant_bus_fault_t *bf, uint32_t id,
                       const uint8_t *buf, uint32_t now)
{
    if (bf->silent || plant_fault_bus_drop(pl, bf->loss_fraction)) {
        return 0;
    }
    return rig_node_rx(n, id, buf, 8, now);
}

/* ---- CSV: the plant runner's columns (plant_csv.h, shared with hil_plant_sim), then the
 * controller's ---- */

static void header(FILE *f)
{
    (void)plant_csv_header(f);
    fprintf(f, ",state,faults,warnings,speed_est_hz,speed_ref_hz,speed_target_hz,"
               "motor_voltage_V,motor_ff_V,duty_a,duty_b,tset_a_degc,tset_b_degc,tref_a_degc,"
               "tref_b_degc,tc_a_degc,tc_b_degc,vib_alpha_amp_rad,vib_beta_amp_rad,ambient_degc,"
               "rx_errors,plant_rx_errors,sched_on,sched_table,sched_index,sched_setpoint_degc,"
               "sched_rejected,sched_reject_count,sched_entry_errors,sched_committed,"
               "motor_current_A,emf_speed_hz,i2t_A2,heater_resid_a_K,heater_resid_b_K,"
               "chamber_xcheck_K,heater_enable_a,heater_enable_b,load_torque_N_m\n");
}

static void row(FILE *f, const plant_truth_t *t, const plant_sensors_t *y, const rig_node_t *n,
                const sil_bus_t *b)
{
    (void)plant_csv_row(f, t, y);
    const ctrl_t *c = &n->ctrl;
    fprintf(f,
            ",%u,%u,%u,%.6f,%.6f,%.4f,%.5f,%.5f,%.6f,%.6f,%.3f,%.3f,%.4f,%.4f,%.3f,%.3f,%.6e,%.6e,"
            "%.4f,%lu,%lu",
            (unsigned)c->sup.state, (unsigned)c->sup.faults, (unsigned)c->sup.warnings,
            (double)c->speed_hz, (double)c->ramp.out, (double)c->target_hz,
            (double)n->out.motor_voltage_V, (double)c->motor_ff_V, (double)n->out.heater_duty[0],
            (double)n->out.heater_duty[1], (double)c->ch[0].target_degc,
            (double)c->ch[1].target_degc, (double)c->ch[0].ref_degc, (double)c->ch[1].ref_degc,
            y->tc_a_degc, y->tc_b_degc, (double)c->vib.amp_alpha_rad, (double)c->vib.amp_beta_rad,
            t->ambient_degc, (unsigned long)n->in.rx_errors,
            (unsigned long)rig_e2e_error_total(&b->rx.cnt));
    const tsched_t *s = &c->sched;
    fprintf(f, ",%d,%u,%u,%.2f,%d,%lu,%lu,%lu", s->on ? 1 : 0, (unsigned)s->active,
            (unsigned)s->index, (double)s->setpoint_degc, s->rejected_flag ? 1 : 0,
            (unsigned long)s->rejected, (unsigned long)s->entry_errors,
            (unsigned long)s->committed);
    const motor_guard_t *m = &c->mguard;
    const heater_guard_t *h = &c->hguard;
    fprintf(f, ",%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%d,%d,%.5f\n", y->motor_current_A, (double)m->emf_hz,
            (double)m->i2t_A2, (double)h->ch[0].resid_K, (double)h->ch[1].resid_K,
            (double)(h->ch[0].resid0_K - h->ch[1].resid0_K), n->out.heater_enable[0] ? 1 : 0,
            n->out.heater_enable[1] ? 1 : 0, (double)m->load_N_m);
}

/* ---- host frames from the scenario events ---- */

typedef struct {
    uint8_t alive_estop, alive_cmd, alive_sp, alive_se, alive_sc, alive_hb;
    long estop_until;
    bool silent;      /**< heartbeat stopped (--at T:host-silent) */
    uint32_t session; /**< [-] HOST_HEARTBEAT.Session */
    bool second;      /**< a second host sends its heartbeat (--at T:host-second) */
    uint8_t alive_hb2;
} host_t;

static void send_heartbeat(rig_node_t *n, uint32_t session, uint8_t *alive, long k)
{
    uint8_t buf[8];
    const rig_host_heartbeat_t hb = {.session = session};
    rig_pack_host_heartbeat(&hb, alive, buf);
    (void)rig_node_rx(n, RIG_ID_HOST_HEARTBEAT, buf, 8, (uint32_t)k * 1000u);
}

/* The simulated host's heartbeat: every 100 ms from tick 1 on, unless silent; the second
 * host's 50 ms later, with a Session of its own. */
static void host_heartbeat(rig_node_t *n, host_t *h, long k)
{
    if (!h->silent && k % 100 == 1) {
        send_heartbeat(n, h->session, &h->alive_hb, k);
    }
    if (h->second && k % 100 == 51) {
        send_heartbeat(n, h->session ^ 0x80000000u, &h->alive_hb2, k);
    }
}

static void sched_op(rig_node_t *n, host_t *h, uint8_t op, uint8_t table, uint8_t count,
                     uint16_t csum, uint32_t now)
{
    const rig_sched_commit_t c = {.op = op,
                                  .table = table,
                                  .follow_a = true,
                                  .follow_b = true,
                                  .count = count,
                                  .checksum = csum};
    uint8_t buf[8];
    rig_pack_sched_commit(&c, &h->alive_sc, buf);
    (void)rig_node_rx(n, RIG_ID_HOST_SCHED_COMMIT, buf, 8, now);
}

/* The schedule transfer: every entry of each table, its COMMIT, then ON; one frame every
 * SCHED_PACE_MS from tick 1 (the DBC's GenMsgDelayTime of HOST_SCHED_ENTRY). */
#define SCHED_PACE_MS 20

typedef struct {
    uint8_t kind; /* 0 entry, 1 commit, 2 on */
    uint8_t table;
    uint8_t index;
} sched_msg_t;

typedef struct {
    const sched_table_t *tab[TSCHED_N_TABLES];
    sched_msg_t msg[TSCHED_N_TABLES * (TSCHED_MAX_ENTRIES + 1u) + 1u];
    int n, next;
} sched_script_t;

static void script_init(sched_script_t *sc, const sched_table_t *ramp, const sched_table_t *steady)
{
    *sc = (sched_script_t){.tab = {ramp, steady}};
    for (uint8_t t = 0; t < TSCHED_N_TABLES; ++t) {
        for (int i = 0; i < sc->tab[t]->n; ++i) {
            sc->msg[sc->n++] = (sched_msg_t){.kind = 0, .table = t, .index = (uint8_t)i};
        }
        if (sc->tab[t]->n > 0) {
            sc->msg[sc->n++] = (sched_msg_t){.kind = 1, .table = t};
        }
    }
    if (sc->n > 0) {
        sc->msg[sc->n++] = (sched_msg_t){.kind = 2};
    }
}

static uint16_t table_checksum(const sched_table_t *t, uint8_t table)
{
    return tsched_checksum(table, (uint8_t)t->n, t->mhz, t->cdeg);
}

static void script_step(sched_script_t *sc, rig_node_t *n, host_t *h, long k)
{
    if (sc->next >= sc->n || k != 1 + (long)SCHED_PACE_MS * sc->next) {
        return;
    }
    const sched_msg_t *m = &sc->msg[sc->next++];
    const uint32_t now = (uint32_t)k * 1000u;
    const sched_table_t *t = sc->tab[m->table];
    if (m->kind == 0) {
        /* the raw values go out exactly: decode(raw) re-encodes to raw */
        const rig_sched_entry_t e = {.table = m->table,
                                     .index = m->index,
                                     .count = (uint8_t)t->n,
                                     .speed_hz = (float)t->mhz[m->index] * 0.001f,
                                     .setpoint_degc = (float)t->cdeg[m->index] * 0.01f};
        uint8_t buf[8];
        rig_pack_sched_entry(&e, &h->alive_se, buf);
        (void)rig_node_rx(n, RIG_ID_HOST_SCHED_ENTRY, buf, 8, now);
    } else if (m->kind == 1) {
        sched_op(n, h, TSCHED_OP_COMMIT, m->table, (uint8_t)t->n, table_checksum(t, m->table), now);
    } else {
        sched_op(n, h, TSCHED_OP_ON, 0, 0, 0, now);
    }
}

static void host_cmd(rig_node_t *n, host_t *h, uint8_t req, double f, double r, uint32_t now)
{
    const rig_host_cmd_t c = {
        .request = req, .target_speed_hz = (float)f, .ramp_rate_hz_s = (float)r};
    uint8_t buf[8];
    rig_pack_host_cmd(&c, &h->alive_cmd, buf);
    (void)rig_node_rx(n, RIG_ID_HOST_CMD, buf, 8, now);
}

static void apply_event(const event_t *e, rig_node_t *n, host_t *h, plant_t *pl, double *amb,
                        long k)
{
    const uint32_t now = (uint32_t)k * 1000u;
    uint8_t buf[8];
    switch (e->kind) {
    case EV_RUN:
        host_cmd(n, h, CTRL_REQ_RUN, e->a, e->b, now);
        break;
    case EV_SPEED:
        host_cmd(n, h, CTRL_REQ_SET_SPEED, e->a, e->b, now);
        break;
    case EV_HOLD:
        host_cmd(n, h, CTRL_REQ_HOLD, 0, 0, now);
        break;
    case EV_STOP:
        host_cmd(n, h, CTRL_REQ_STOP, 0, 0, now);
        break;
    case EV_CLEAR:
        host_cmd(n, h, CTRL_REQ_CLEAR_FAULTS, 0, 0, now);
        break;
    case EV_ESTOP:
        h->estop_until = k + 100;
        break;
    case EV_CHAMBERS:
    case EV_CHAMBERS_OFF: {
        const bool on = e->kind == EV_CHAMBERS;
        const rig_setpoint_t s = {.enable_a = on,
                                  .enable_b = on,
                                  .tref_a_degc = on ? (float)e->a : 25.0f,
                                  .tref_b_degc = on ? (float)e->b : 25.0f};
        rig_pack_setpoint(&s, &h->alive_sp, buf);
        (void)rig_node_rx(n, RIG_ID_HOST_SETPOINT, buf, 8, now);
        break;
    }
    case EV_AMBIENT:
        *amb = e->a;
        plant_set_ambient(pl, *amb);
        break;
    case EV_SCHED_ON:
        sched_op(n, h, TSCHED_OP_ON, 0, 0, 0, now);
        break;
    case EV_SCHED_OFF:
        sched_op(n, h, TSCHED_OP_OFF, 0, 0, 0, now);
        break;
    case EV_SCHED_CLEAR:
        sched_op(n, h, TSCHED_OP_CLEAR, 0, 0, 0, now);
        break;
    case EV_HOST_SILENT:
        h->silent = true;
        break;
    case EV_HOST_BACK:
        h->silent = false;
        break;
    case EV_HOST_RESTART: /* a new process: another Session, every counter from 0 */
        *h = (host_t){.estop_until = h->estop_until,
                      .session = h->session % 0x7FFFFFFFu + 1u,
                      .second = h->second};
        break;
    case EV_HOST_SECOND:
        h->second = true;
        break;
    }
}

static int setup_plant(const args_t *a, plant_params_t *p)
{
    char err[256];
    if (plant_params_builtin(p, a->config) != PLANT_OK) {
        return bad("--config must be steel or sma", a->config);
    }
    if (a->params_file != NULL &&
        plant_params_load_file(p, a->params_file, err, sizeof err) != PLANT_OK) {
        fprintf(stderr, "rig_sil: %s\n", err);
        return RIG_EXIT_USAGE;
    }
    for (int i = 0; i < a->n_sets; ++i) {
        if (plant_params_set_text(p, a->sets[i], err, sizeof err) != PLANT_OK) {
            fprintf(stderr, "rig_sil: --set %s\n", err);
            return RIG_EXIT_USAGE;
        }
    }
    if (plant_params_validate(p, err, sizeof err) != PLANT_OK) {
        fprintf(stderr, "rig_sil: plant parameters: %s\n", err);
        return RIG_EXIT_USAGE;
    }
    return 0;
}

/* The run's verdict for programs (--result): one JSON object, every count a number. */
static int write_result(const char *path, long n_ticks, const rig_node_t *node,
                        const sil_bus_t *bus)
{
    FILE *f = fopen(path, "w");
    if (f == NULL) {
        return -errno;
    }
    const tsched_t *ts = &node->ctrl.sched;
    fprintf(f,
            "{\"ticks\": %ld, \"state\": %u, \"faults\": %lu, \"warnings\": %lu, "
            "\"rx_errors\": %lu, \"tick_errors\": %ld, \"plant_rx_errors\": %lu, "
            "\"sched_committed\": %lu, \"sched_rejected\": %lu, \"sched_entry_errors\": %lu, "
            "\"sched_last_error\": %u, \"sched_on\": %s, \"sched_table_changes\": %lu}\n",
            n_ticks, (unsigned)node->ctrl.sup.state, (unsigned long)node->ctrl.sup.faults,
            (unsigned long)node->ctrl.sup.warnings, (unsigned long)node->in.rx_errors,
            bus->tick_errors, (unsigned long)rig_e2e_error_total(&bus->rx.cnt),
            (unsigned long)ts->committed, (unsigned long)ts->rejected,
            (unsigned long)ts->entry_errors, (unsigned)ts->last_error, ts->on ? "true" : "false",
            (unsigned long)ts->table_changes);
    const int werr = ferror(f);
    if (fclose(f) != 0 || werr) {
        return errno != 0 ? -errno : -EIO;
    }
    return 0;
}

int main(int argc, char **argv)
{
    static args_t a;
    int rc = parse_args(argc, argv, &a);
    if (rc != 0) {
        return rc;
    }
    static plant_params_t p;
    rc = setup_plant(&a, &p);
    if (rc != 0) {
        return rc;
    }
    static sched_table_t sched_tab[TSCHED_N_TABLES];
    rc = load_schedules(&a, &sched_tab[TSCHED_RAMP], &sched_tab[TSCHED_STEADY]);
    if (rc != 0) {
        return rc;
    }
    static sched_script_t script;
    script_init(&script, &sched_tab[TSCHED_RAMP], &sched_tab[TSCHED_STEADY]);
    for (uint8_t t = 0; t < TSCHED_N_TABLES; ++t) {
        if (sched_tab[t].n > 0) {
            fprintf(stderr, "rig_sil: schedule %s table: %d entries, checksum 0x%04x\n",
                    t == TSCHED_RAMP ? "ramp" : "steady", sched_tab[t].n,
                    (unsigned)table_checksum(&sched_tab[t], t));
        }
    }
    static plant_t pl;
    plant_init(&pl, &p, a.temp_c, (uint64_t)a.seed);
    if (plant_last_error(&pl)[0] != '\0') {
        fprintf(stderr, "rig_sil: plant: %s\n", plant_last_error(&pl));
        return RIG_EXIT_USAGE;
    }
    for (int i = 0; i < a.n_faults; ++i) {
        char err[PLANT_ERR_MSG_SIZE];
        if (plant_fault_inject(&pl, &a.faults[i], err, sizeof err) < 0) {
            fprintf(stderr, "rig_sil: --fault: %s\n", err);
            return RIG_EXIT_USAGE;
        }
    }
    const double amb0 = p.ambient_degc;
    double amb = amb0;

    static sil_bus_t bus;
    (void)rig_e2e_rx_init(&bus.rx, PLANT_RX, sizeof PLANT_RX / sizeof PLANT_RX[0]);
    const rig_node_io_t io = {.tx = bus_tx, .user = &bus};
    static rig_node_t node;
    ctrl_calib_t cal;
    ctrl_calib_default(&cal);
    cal.fault_mask = (uint32_t)a.fault_mask;
    if (a.rate_up > 0.0) {
        cal.chamber.ref_rate_up = (float)a.rate_up;
    }
    if (a.fast_tau > 0.0) {
        cal.chamber.fast_tau_s = (float)a.fast_tau;
    }
    if (a.fast_up > 0.0) {
        cal.chamber.fast_headroom_up = (float)a.fast_up;
        cal.chamber.fast_headroom_dn = (float)a.fast_dn;
    }
    if (rig_node_init(&node, &cal, &io, true) != 0) {
        fprintf(stderr, "rig_sil: controller init failed\n");
        return RIG_EXIT_RUNTIME;
    }

    FILE *f = NULL;
    if (cli_output_open(PROG, "--out", a.out, &f) != 0) {
        return RIG_EXIT_USAGE;
    }
    header(f);

    /* Session: nonzero (the DBC's range), from the seed so runs repeat bit for bit */
    host_t host = {.estop_until = -1, .session = (uint32_t)(a.seed % 0xFFFFFFFFu) + 1u};
    uint8_t al_enc = 0, al_acc = 0, al_th = 0, al_st = 0;
    bool contact_10ms = false;
    const long n_ticks = lround(a.duration_s * 1000.0);
    const long every = lround(1000.0 / a.rate_hz);
    plant_sensors_t y = {0};
    for (long k = 1; k <= n_ticks; ++k) {
        if (a.drift_amp != 0.0) {
            amb = amb0 + a.drift_amp * sin(2.0 * PLANT_PI * (double)k * 1e-3 / a.drift_period);
            plant_set_ambient(&pl, amb);
        }
        plant_set_heater_power(&pl, PLANT_CHAMBER_A, bus.heater_power[0]);
        plant_set_heater_power(&pl, PLANT_CHAMBER_B, bus.heater_power[1]);
        if (plant_step_1ms(&pl, &bus.act, &y) != PLANT_OK) {
            fprintf(stderr, "rig_sil: simulation error at t = %.3f s: %s\n", (double)k * 1e-3,
                    plant_last_error(&pl));
            rc = RIG_EXIT_RUNTIME;
            break;
        }
        (void)plant_fault_log_events(&pl, stderr, "rig_sil");
        contact_10ms = contact_10ms || y.contact;
        plant_bus_fault_t bf;
        plant_fault_bus(&pl, &bf);
        /* the plant's clock as its frames carry it (clock_late / clock_frozen) */
        const uint16_t tick = (uint16_t)((uint32_t)k - bf.clock_lag);
        const uint32_t now = (uint32_t)k * 1000u;
        uint8_t buf[8];
        if (k % 10 == 0) {
            const bool open_a = !isfinite(y.tc_a_degc), open_b = !isfinite(y.tc_b_degc);
            const rig_thermo_t th = {.tick = tick,
                                     .tc_fault_a = open_a,
                                     .tc_fault_b = open_b,
                                     .temp_a_degc = open_a ? 0.0f : (float)y.tc_a_degc,
                                     .temp_b_degc = open_b ? 0.0f : (float)y.tc_b_degc};
            rig_pack_thermo(&th, &al_th, buf);
            plant_frame(&node, &pl, &bf, RIG_ID_PLANT_THERMO, buf, now);
        }
        if (k % 10 == 5) {
            const rig_plant_status_t st = {.contact = contact_10ms, .tick = tick};
            rig_pack_plant_status(&st, &al_st, buf);
            plant_frame(&node, &pl, &bf, RIG_ID_PLANT_STATUS, buf, now);
            contact_10ms = false;
        }
        const rig_accel_t ac = {.tick = tick,
                                .accel_x_m_s2 = (float)y.accel_x_m_s2,
                                .accel_y_m_s2 = (float)y.accel_y_m_s2,
                                .motor_current_A = (float)y.motor_current_A};
        rig_pack_accel(&ac, &al_acc, buf);
        plant_frame(&node, &pl, &bf, RIG_ID_PLANT_ACCEL, buf, now);

        /* the simulated host lives on the simulation's clock, not on the plant's tick
         * (which a bus fault may freeze) */
        rig_node_set_host_clock(&node, (uint32_t)k * 1000u);
        host_heartbeat(&node, &host, k);
        script_step(&script, &node, &host, k);
        for (int i = 0; i < a.n_ev; ++i) {
            if (a.ev[i].tick == k) {
                apply_event(&a.ev[i], &node, &host, &pl, &amb, k);
            }
        }
        if (k <= host.estop_until && k % 10 == 0) {
            const rig_estop_t es = {.estop = true};
            rig_pack_estop(&es, &host.alive_estop, buf);
            (void)rig_node_rx(&node, RIG_ID_HOST_ESTOP, buf, 8, now);
        }

        const rig_enc_probe_t ep = {.encoder_low = (uint16_t)(y.encoder_count & RIG_ENC_WIRE_MASK),
                                    .tick = tick,
                                    .probe_x_m = (float)y.probe_x_m,
                                    .probe_y_m = (float)y.probe_y_m};
        rig_pack_enc_probe(&ep, &al_enc, buf);
        bus.expect_tick = tick;
        if (plant_frame(&node, &pl, &bf, RIG_ID_PLANT_ENC_PROBE, buf, now) == RIG_NODE_TICK) {
            rig_node_step(&node, rig_node_tick_time_us(&node), 0.001f);
        } else {
            rig_node_step(&node, now, 0.001f); /* closing frame lost: the board's own clock */
        }
        for (int b = 0; b < bf.babble_frames && !bf.silent; ++b) {
            (void)rig_node_rx(&node, RIG_ID_PLANT_ENC_PROBE, buf, 8, now); /* babbling node */
        }
        if (k % every == 0) {
            row(f, &pl.truth, &y, &node, &bus);
        }
    }
    if (cli_output_close(PROG, "--out", a.out, f) != 0 && rc == 0) {
        rc = RIG_EXIT_RUNTIME;
    }
    fprintf(stderr,
            "rig_sil: %ld ticks, state %u, faults 0x%04x, warnings 0x%04x, rx errors %lu, "
            "tick errors %ld, plant-side rx errors %lu\n",
            n_ticks, (unsigned)node.ctrl.sup.state, (unsigned)node.ctrl.sup.faults,
            (unsigned)node.ctrl.sup.warnings, (unsigned long)node.in.rx_errors, bus.tick_errors,
            (unsigned long)rig_e2e_error_total(&bus.rx.cnt));
    const tsched_t *ts = &node.ctrl.sched;
    if (script.n > 0 || ts->committed > 0 || ts->rejected > 0 || ts->entry_errors > 0) {
        fprintf(stderr,
                "rig_sil: schedule: %lu tables committed, %lu rejected, %lu entry errors, last "
                "error %u, %s, %lu ramp/steady switches\n",
                (unsigned long)ts->committed, (unsigned long)ts->rejected,
                (unsigned long)ts->entry_errors, (unsigned)ts->last_error, ts->on ? "on" : "off",
                (unsigned long)ts->table_changes);
    }
    if (a.result != NULL && write_result(a.result, n_ticks, &node, &bus) != 0) {
        fprintf(stderr, "rig_sil: cannot write %s: %s\n", a.result, strerror(errno));
        return 3;
    }
    return rc;
}
