/* hil_plant_sim: offline open-loop runner of the plant (the paper's simulations), CSV out. */
#include "hil_plant/plant.h"
#include "hil_plant/plant_csv.h"

#include "cli_args.h"

#include <errno.h>
#include <float.h>
#include <getopt.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char USAGE[] =
    "usage: hil_plant_sim [options] (--speed-hz F | --ramp-hz F0:F1:S | --release-alpha-deg A\n"
    "                                | --sweep-hz SPEC)\n"
    "\n"
    "Runs the hil_plant model open-loop as the paper's simulations do: the shaft speed is\n"
    "prescribed (no motor), both heat-chamber air temperatures are prescribed (no heaters).\n"
    "\n"
    "configuration\n"
    "  --config steel|sma       builtin parameter set (default steel)\n"
    "  --params FILE            apply a config file on top (format: hil_plant/README.md)\n"
    "  --set FIELD=VALUE        override one parameter (repeatable; after --params)\n"
    "  --temp-degc T            both chambers held at T degC, -20..120; springs and magnets\n"
    "                           start in equilibrium with it (default 25)\n"
    "  --temp-switch-degc T2:AT at time AT s (0..--duration-s) the air steps to T2 degC\n"
    "  --seed N                 noise seed, 0..2^64-1 (default 1)\n"
    "  --fault SPEC             inject a fault (repeatable, at most 16): KIND[,key=value..],\n"
    "                           e.g. probe_stuck,axis=x,start_s=2 or\n"
    "                           imbalance,imbalance_kg_m2=3e-5,start_s=5,duration_s=2;\n"
    "                           kinds, keys, time patterns: hil_plant/README.md. Onsets and\n"
    "                           ends go to stderr; column fault_active_bits has their bits\n"
    "\n"
    "scenario (exactly one)\n"
    "  --speed-hz F             constant speed F Hz from t = 0, |F| <= 50\n"
    "  --ramp-hz F0:F1:S        constant acceleration from F0 to F1 Hz (|F| <= 50) in S s\n"
    "                           (0.001..86400), then hold F1\n"
    "  --release-alpha-deg A    no rotation; release from alpha = A deg at rest, |A| <= 5\n"
    "  --release-beta-deg B     no rotation; release from beta = B deg at rest, |B| <= 5\n"
    "  --release-housing-mm X:Y with a release: the upper housing starts at (X, Y) mm too,\n"
    "                           |X|, |Y| <= 20 (a release in a mode shape, e.g. the first's)\n"
    "  --check-fault SPEC       check a fault spec: print it in canonical form and exit 0, or\n"
    "                           its error and exit 2 (the scenario loader uses this)\n"
    "  --dump-params            print every parameter as a config file (field = value) and\n"
    "                           exit (after --config, --params, --set)\n"
    "  --linearise              print the Jacobian of the state derivative at the initial\n"
    "                           state (speed --speed-hz, default 0) as CSV, one row per\n"
    "                           state, header = state names (plant.h PLANT_X_* layout)\n"
    "  --sweep-hz SPEC          stepped steady-state sweep; SPEC = F0:F1:STEP[,F0:F1:STEP..]\n"
    "                           (0 <= F <= 50 Hz, STEP >= 0.001 Hz, at most 16 segments and\n"
    "                           10000 speeds; F1 < F0 sweeps down); at each speed: ramp for\n"
    "                           --step-ramp-s,\n"
    "                           dwell --dwell-s, measure the fundamental harmonic over the\n"
    "                           last --measure-s (whole revolutions). One CSV row per speed.\n"
    "  --dwell-s D              sweep: time at each speed including measurement, 0.001..3600\n"
    "                           (default 6)\n"
    "  --measure-s M            sweep: measurement window, 0.001..D (default 2)\n"
    "  --step-ramp-s R          sweep: speed-change ramp between steps, 0..3600 (default 0.2)\n"
    "  --settle-s S             sweep: extra dwell at the first speed, 0..3600 (default 10)\n"
    "\n"
    "output\n"
    "  --duration-s D           simulated time, 0.001..86400 (time series; default 10)\n"
    "  --rate-hz R              output rate, divides 1000 (default 1000)\n"
    "  --out PATH               CSV file, '-' = stdout (default '-')\n"
    "  --help                   this text\n"
    "\n"
    "Time-series CSV columns (units in the header): t_s, speed_hz, alpha_rad, beta_rad, x_m,\n"
    "y_m, their rates, spring tensions and forces (neg_x, pos_x, neg_y, pos_y), SMA internal\n"
    "forces, chamber air A/B, spring and magnet temperatures, bearing-b relative radius,\n"
    "contact force and flag, probe and accelerometer readings.\n"
    "Sweep CSV columns: speed_hz, alpha_amp_deg, beta_amp_deg, x_amp_m, y_amp_m,\n"
    "rel_b_max_m, contact_flag, contact_substeps.\n"
    "Exit status (README.md): 0 ok, 2 bad arguments or parameters, 3 simulation error\n"
    "(NaN/Inf) or a write that failed.\n";

/* Argument ranges (closed intervals; --help lists them). */
#define SPEED_MAX_HZ      50.0    /* [Hz] |prescribed speed| (schedule wire range 0..50 Hz) */
#define TEMP_MIN_DEGC     -20.0   /* [degC] chamber air / initial temperature */
#define TEMP_MAX_DEGC     120.0   /* [degC] */
#define RELEASE_MAX_DEG   5.0     /* [deg] release tilt (the node's CMD_RELEASE bound) */
#define DURATION_MAX_S    86400.0 /* [s] simulated time of one run (one day) */
#define SWEEP_TIME_MAX_S  3600.0  /* [s] dwell, measure, step ramp, settle of a sweep */
#define SWEEP_STEP_MIN_HZ 1e-3    /* [Hz] smallest sweep step */
#define SWEEP_MAX_POINTS  10000   /* speeds of one sweep, all segments */

typedef enum { SC_NONE, SC_SPEED, SC_RAMP, SC_RELEASE, SC_SWEEP, SC_LINEARISE } scenario_t;

#define MAX_SEGMENTS 16
typedef struct {
    double f0, f1, step;
} segment_t;

typedef struct {
    const char *config;
    const char *params_file;
    const char *sets[64];
    int n_sets;
    double temp_c;
    double switch_temp_c, switch_at_s;
    bool has_switch;
    uint64_t seed;
    scenario_t sc;
    double speed_hz;
    double ramp_f0, ramp_f1, ramp_s;
    double release_deg;
    int release_axis;          /* 0 alpha, 1 beta */
    double release_housing[2]; /* [m] x, y of the upper housing at the release */
    bool linearise;
    bool dump;
    segment_t seg[MAX_SEGMENTS];
    int n_seg;
    double dwell_s, measure_s, step_ramp_s, settle_s;
    double duration_s;
    double rate_hz;
    const char *out;
    plant_fault_t faults[PLANT_MAX_FAULTS];
    int n_faults;
} args_t;

static const char PROG[] = "hil_plant_sim";

static int fail(const char *fmt, const char *a, const char *b)
{
    fprintf(stderr, "%s: ", PROG);
    fprintf(stderr, fmt, a, b);
    fprintf(stderr, " (see hil_plant_sim --help)\n");
    return RIG_EXIT_USAGE;
}

enum {
    OPT_CONFIG = 256,
    OPT_PARAMS,
    OPT_FAULT,
    OPT_SET,
    OPT_TEMP,
    OPT_TEMP_SWITCH,
    OPT_SEED,
    OPT_SPEED,
    OPT_RAMP,
    OPT_REL_A,
    OPT_REL_B,
    OPT_REL_HOUSING,
    OPT_DUMP,
    OPT_CHECK_FAULT,
    OPT_LIN,
    OPT_SWEEP,
    OPT_DWELL,
    OPT_MEASURE,
    OPT_STEP_RAMP,
    OPT_SETTLE,
    OPT_DURATION,
    OPT_RATE,
    OPT_OUT,
};

static const struct option LONG_OPTS[] = {
    {"config", required_argument, NULL, OPT_CONFIG},
    {"params", required_argument, NULL, OPT_PARAMS},
    {"fault", required_argument, NULL, OPT_FAULT},
    {"set", required_argument, NULL, OPT_SET},
    {"temp-degc", required_argument, NULL, OPT_TEMP},
    {"temp-switch-degc", required_argument, NULL, OPT_TEMP_SWITCH},
    {"seed", required_argument, NULL, OPT_SEED},
    {"speed-hz", required_argument, NULL, OPT_SPEED},
    {"ramp-hz", required_argument, NULL, OPT_RAMP},
    {"release-alpha-deg", required_argument, NULL, OPT_REL_A},
    {"release-beta-deg", required_argument, NULL, OPT_REL_B},
    {"release-housing-mm", required_argument, NULL, OPT_REL_HOUSING},
    {"dump-params", no_argument, NULL, OPT_DUMP},
    {"check-fault", required_argument, NULL, OPT_CHECK_FAULT},
    {"linearise", no_argument, NULL, OPT_LIN},
    {"sweep-hz", required_argument, NULL, OPT_SWEEP},
    {"dwell-s", required_argument, NULL, OPT_DWELL},
    {"measure-s", required_argument, NULL, OPT_MEASURE},
    {"step-ramp-s", required_argument, NULL, OPT_STEP_RAMP},
    {"settle-s", required_argument, NULL, OPT_SETTLE},
    {"duration-s", required_argument, NULL, OPT_DURATION},
    {"rate-hz", required_argument, NULL, OPT_RATE},
    {"out", required_argument, NULL, OPT_OUT},
    {"help", no_argument, NULL, 'h'},
    {"temp-c", optional_argument, NULL, CLI_OPT_RENAMED},
    {"temp-switch-c", optional_argument, NULL, CLI_OPT_RENAMED},
    {NULL, 0, NULL, 0},
};

static const cli_renamed_t RENAMED[] = {
    {"temp-c", "temp-degc"},
    {"temp-switch-c", "temp-switch-degc"},
};

/* Parse one --sweep-hz segment list into a->seg. */
static int parse_sweep(const char *v, args_t *a)
{
    static const cli_field_t SEG[3] = {{"F0", 0.0, SPEED_MAX_HZ, "Hz"},
                                       {"F1", 0.0, SPEED_MAX_HZ, "Hz"},
                                       {"STEP", SWEEP_STEP_MIN_HZ, SPEED_MAX_HZ, "Hz"}};
    char buf[512];
    if (strlen(v) >= sizeof buf) {
        return fail("--sweep-hz: '%s' is too long%s", v, "");
    }
    strcpy(buf, v);
    long points = 0;
    char *save = NULL;
    for (char *tok = strtok_r(buf, ",", &save); tok != NULL; tok = strtok_r(NULL, ",", &save)) {
        double t3[3];
        if (a->n_seg >= MAX_SEGMENTS) {
            return fail("--sweep-hz: more than 16 segments in '%s'%s", v, "");
        }
        if (cli_tuple(PROG, "--sweep-hz", tok, ':', 3, SEG, t3) != 0) {
            return RIG_EXIT_USAGE;
        }
        points += lround(floor(fabs(t3[1] - t3[0]) / t3[2] + 1e-9)) + 1;
        if (points > SWEEP_MAX_POINTS) {
            char n[32];
            snprintf(n, sizeof n, "%d", SWEEP_MAX_POINTS);
            return fail("--sweep-hz: '%s' has more than %s speeds", v, n);
        }
        a->seg[a->n_seg++] = (segment_t){t3[0], t3[1], t3[2]};
    }
    if (a->n_seg == 0) {
        return fail("--sweep-hz: '%s' has no segment%s", v, "");
    }
    return 0;
}

static int set_scenario(args_t *a, scenario_t sc, const char *opt)
{
    if (a->sc != SC_NONE) {
        return fail("%s: only one of --speed-hz, --ramp-hz, --release-alpha-deg, "
                    "--release-beta-deg, --sweep-hz%s",
                    opt, "");
    }
    a->sc = sc;
    return 0;
}

static int parse_option(int opt, const char *v, void *user)
{
    args_t *a = user;
    static const cli_field_t SWITCH[2] = {{"T2", TEMP_MIN_DEGC, TEMP_MAX_DEGC, "degC"},
                                          {"AT", 0.0, DURATION_MAX_S, "s"}};
    static const cli_field_t RAMP[3] = {{"F0", -SPEED_MAX_HZ, SPEED_MAX_HZ, "Hz"},
                                        {"F1", -SPEED_MAX_HZ, SPEED_MAX_HZ, "Hz"},
                                        {"SECONDS", 1e-3, DURATION_MAX_S, "s"}};
    int rc = 0;
    switch (opt) {
    case OPT_CONFIG:
        if (strcmp(v, "steel") != 0 && strcmp(v, "sma") != 0) {
            return fail("--config: '%s' is not steel or sma%s", v, "");
        }
        a->config = v;
        break;
    case OPT_PARAMS:
        a->params_file = v;
        break;
    case OPT_CHECK_FAULT: {
        char err[PLANT_ERR_MSG_SIZE], text[PLANT_FAULT_SPEC_SIZE];
        plant_fault_t f;
        if (plant_fault_parse(v, &f, err, sizeof err) != PLANT_OK) {
            fprintf(stderr, "hil_plant_sim: --check-fault: %s\n", err);
            exit(2);
        }
        if (plant_fault_format(&f, text, sizeof text) < 0 || puts(text) < 0 || fflush(stdout)) {
            exit(3);
        }
        exit(0);
    }
    case OPT_FAULT: {
        char err[PLANT_ERR_MSG_SIZE];
        if (a->n_faults >= PLANT_MAX_FAULTS) {
            return fail("--fault: more than 16 faults ('%s')%s", v, "");
        }
        if (plant_fault_parse(v, &a->faults[a->n_faults], err, sizeof err) != PLANT_OK) {
            return fail("--fault: %s%s", err, "");
        }
        a->n_faults++;
        break;
    }
    case OPT_SET:
        if (a->n_sets >= 64) {
            return fail("--set: more than 64 overrides ('%s')%s", v, "");
        }
        a->sets[a->n_sets++] = v;
        break;
    case OPT_TEMP:
        rc = cli_double(PROG, "--temp-degc", v, TEMP_MIN_DEGC, TEMP_MAX_DEGC, "degC", &a->temp_c);
        break;
    case OPT_TEMP_SWITCH: {
        double t2[2] = {0.0, 0.0};
        rc = cli_tuple(PROG, "--temp-switch-degc", v, ':', 2, SWITCH, t2);
        a->switch_temp_c = t2[0];
        a->switch_at_s = t2[1];
        a->has_switch = true;
        break;
    }
    case OPT_SEED:
        rc = cli_u64(PROG, "--seed", v, 0, UINT64_MAX, &a->seed);
        break;
    case OPT_SPEED:
        rc = set_scenario(a, SC_SPEED, "--speed-hz");
        if (rc == 0) {
            rc = cli_double(PROG, "--speed-hz", v, -SPEED_MAX_HZ, SPEED_MAX_HZ, "Hz", &a->speed_hz);
        }
        break;
    case OPT_RAMP: {
        double t3[3] = {0.0, 0.0, 0.0};
        rc = set_scenario(a, SC_RAMP, "--ramp-hz");
        if (rc == 0) {
            rc = cli_tuple(PROG, "--ramp-hz", v, ':', 3, RAMP, t3);
        }
        a->ramp_f0 = t3[0];
        a->ramp_f1 = t3[1];
        a->ramp_s = t3[2];
        break;
    }
    case OPT_REL_A:
    case OPT_REL_B: {
        const char *name = opt == OPT_REL_A ? "--release-alpha-deg" : "--release-beta-deg";
        rc = set_scenario(a, SC_RELEASE, name);
        a->release_axis = opt == OPT_REL_B ? 1 : 0;
        if (rc == 0) {
            rc = cli_double(PROG, name, v, -RELEASE_MAX_DEG, RELEASE_MAX_DEG, "deg",
                            &a->release_deg);
        }
        break;
    }
    case OPT_REL_HOUSING: {
        static const cli_field_t HOUSING[2] = {{"X", -20.0, 20.0, "mm"}, {"Y", -20.0, 20.0, "mm"}};
        double xy[2] = {0.0, 0.0};
        rc = cli_tuple(PROG, "--release-housing-mm", v, ':', 2, HOUSING, xy);
        a->release_housing[0] = xy[0] * 1e-3;
        a->release_housing[1] = xy[1] * 1e-3;
        break;
    }
    case OPT_DUMP:
        a->dump = true;
        break;
    case OPT_LIN:
        a->linearise = true;
        break;
    case OPT_SWEEP:
        rc = set_scenario(a, SC_SWEEP, "--sweep-hz");
        if (rc == 0) {
            rc = parse_sweep(v, a);
        }
        break;
    case OPT_DWELL:
        rc = cli_double(PROG, "--dwell-s", v, 1e-3, SWEEP_TIME_MAX_S, "s", &a->dwell_s);
        break;
    case OPT_MEASURE:
        rc = cli_double(PROG, "--measure-s", v, 1e-3, SWEEP_TIME_MAX_S, "s", &a->measure_s);
        break;
    case OPT_STEP_RAMP:
        rc = cli_double(PROG, "--step-ramp-s", v, 0.0, SWEEP_TIME_MAX_S, "s", &a->step_ramp_s);
        break;
    case OPT_SETTLE:
        rc = cli_double(PROG, "--settle-s", v, 0.0, SWEEP_TIME_MAX_S, "s", &a->settle_s);
        break;
    case OPT_DURATION:
        rc = cli_double(PROG, "--duration-s", v, 1e-3, DURATION_MAX_S, "s", &a->duration_s);
        break;
    case OPT_RATE:
        rc = cli_double(PROG, "--rate-hz", v, 1e-3, 1000.0, "Hz", &a->rate_hz);
        if (rc == 0 && fabs(1000.0 / a->rate_hz - round(1000.0 / a->rate_hz)) > 1e-9) {
            return fail("--rate-hz: '%s' does not divide 1000 Hz%s", v, "");
        }
        break;
    case OPT_OUT:
        a->out = v;
        break;
    default:
        return RIG_EXIT_USAGE; /* getopt_long printed the reason */
    }
    return rc == 0 ? 0 : RIG_EXIT_USAGE;
}

static int parse_args(int argc, char **argv, args_t *a)
{
    memset(a, 0, sizeof(*a));
    a->config = "steel";
    a->temp_c = 25.0;
    a->seed = 1;
    a->dwell_s = 6.0;
    a->measure_s = 2.0;
    a->step_ramp_s = 0.2;
    a->settle_s = 10.0;
    a->duration_s = 10.0;
    a->rate_hz = 1000.0;
    a->out = "-";
    static const char *const usage[] = {USAGE, NULL};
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
    if (a->linearise) {
        if (a->sc != SC_NONE && a->sc != SC_SPEED) {
            return fail("--linearise takes only --speed-hz as scenario%s%s", "", "");
        }
        a->sc = SC_LINEARISE;
    }
    if (a->sc == SC_NONE && !a->dump) {
        return fail("no scenario: give --speed-hz, --ramp-hz, --release-alpha-deg, "
                    "--release-beta-deg or --sweep-hz%s%s",
                    "", "");
    }
    if (a->sc == SC_SWEEP && a->measure_s > a->dwell_s) {
        return fail("--measure-s must not exceed --dwell-s%s%s", "", "");
    }
    if (a->has_switch && a->sc != SC_SWEEP && a->switch_at_s > a->duration_s) {
        return fail("--temp-switch-degc: AT is after --duration-s%s%s", "", "");
    }
    return 0;
}

static int setup_params(const args_t *a, plant_params_t *p)
{
    (void)plant_params_builtin(p, a->config);
    char err[256];
    if (a->params_file != NULL && plant_params_load_file(p, a->params_file, err, sizeof err)) {
        fprintf(stderr, "hil_plant_sim: %s\n", err);
        return RIG_EXIT_USAGE;
    }
    for (int i = 0; i < a->n_sets; i++) {
        if (plant_params_set_text(p, a->sets[i], err, sizeof err) != PLANT_OK) {
            fprintf(stderr, "hil_plant_sim: --set %s\n", err);
            return RIG_EXIT_USAGE;
        }
    }
    if (plant_params_validate(p, err, sizeof err) != PLANT_OK) {
        fprintf(stderr, "hil_plant_sim: parameters: %s\n", err);
        return RIG_EXIT_USAGE;
    }
    return 0;
}

/* The plant's CSV columns come from the library (plant_csv.h), shared with rig_sil. */
static void header(FILE *f)
{
    (void)plant_csv_header(f);
    fputc('\n', f);
}

static void row(FILE *f, const plant_truth_t *t, const plant_sensors_t *y)
{
    (void)plant_csv_row(f, t, y);
    fputc('\n', f);
}

static int step(plant_t *pl, plant_sensors_t *y)
{
    const int rc = plant_step_1ms(pl, NULL, y);
    (void)plant_fault_log_events(pl, stderr, "hil_plant_sim");
    if (rc != PLANT_OK) {
        fprintf(stderr, "hil_plant_sim: simulation error: %s\n", plant_last_error(pl));
        return RIG_EXIT_RUNTIME;
    }
    return 0;
}

static void apply_switch(plant_t *pl, const args_t *a)
{
    if (a->has_switch && pl->truth.t_s >= a->switch_at_s - 1e-9 &&
        pl->truth.t_s < a->switch_at_s + 0.5e-3) {
        plant_prescribe_air(pl, PLANT_CHAMBER_A, a->switch_temp_c);
        plant_prescribe_air(pl, PLANT_CHAMBER_B, a->switch_temp_c);
    }
}

static int run_series(plant_t *pl, const args_t *a, FILE *f)
{
    const double w2pi = 2.0 * PLANT_PI;
    if (a->sc == SC_SPEED) {
        plant_prescribe_speed(pl, w2pi * a->speed_hz, 0.0);
    } else if (a->sc == SC_RAMP) {
        plant_prescribe_speed(pl, w2pi * a->ramp_f0, w2pi * (a->ramp_f1 - a->ramp_f0) / a->ramp_s);
    } else {
        plant_prescribe_speed(pl, 0.0, 0.0);
        double q[4] = {0.0, 0.0, 0.0, 0.0};
        q[a->release_axis] = a->release_deg * PLANT_PI / 180.0;
        q[2] = a->release_housing[0];
        q[3] = a->release_housing[1];
        const double qd[4] = {0.0, 0.0, 0.0, 0.0};
        plant_set_mech_state(pl, q, qd);
    }
    header(f);
    plant_sensors_t y = {0};
    const long n = lround(a->duration_s * 1000.0);
    const long every = lround(1000.0 / a->rate_hz);
    row(f, &pl->truth, &y);
    bool ramp_done = false;
    for (long k = 1; k <= n; k++) {
        apply_switch(pl, a);
        const int rc = step(pl, &y);
        if (rc != 0) {
            return rc;
        }
        if (a->sc == SC_RAMP && !ramp_done && pl->truth.t_s >= a->ramp_s - 1e-9) {
            plant_prescribe_speed(pl, w2pi * a->ramp_f1, 0.0);
            ramp_done = true;
        }
        if (k % every == 0) {
            row(f, &pl->truth, &y);
        }
    }
    return 0;
}

/* Fundamental-harmonic accumulator over whole revolutions. */
typedef struct {
    double re[4], im[4];
    int n;
    double rel_b_max;
    bool contact;
} harm_t;

static int run_ms(plant_t *pl, long ms, harm_t *h, const args_t *a)
{
    plant_sensors_t y;
    for (long k = 0; k < ms; k++) {
        apply_switch(pl, a);
        const int rc = step(pl, &y);
        if (rc != 0) {
            return rc;
        }
        if (h != NULL) {
            const plant_truth_t *t = &pl->truth;
            const double c = cos(t->theta_rad), s = sin(t->theta_rad);
            for (int i = 0; i < 4; i++) {
                h->re[i] += t->q[i] * c;
                h->im[i] += t->q[i] * s;
            }
            h->n++;
            h->rel_b_max = fmax(h->rel_b_max, hypot(t->rel_b_m[0], t->rel_b_m[1]));
            h->contact = h->contact || y.contact;
        }
    }
    return 0;
}

static int run_sweep(plant_t *pl, const args_t *a, FILE *f)
{
    const double w2pi = 2.0 * PLANT_PI;
    fprintf(f, "speed_hz,alpha_amp_deg,beta_amp_deg,x_amp_m,y_amp_m,rel_b_max_m,contact_flag,"
               "contact_substeps\n");
    double f_now = a->seg[0].f0;
    plant_prescribe_speed(pl, w2pi * f_now, 0.0);
    int rc = run_ms(pl, lround(a->settle_s * 1000.0), NULL, a);
    for (int s = 0; s < a->n_seg && rc == 0; s++) {
        const segment_t *g = &a->seg[s];
        const double dir = (g->f1 >= g->f0) ? 1.0 : -1.0;
        const long npts = lround(floor(fabs(g->f1 - g->f0) / g->step + 1e-9)) + 1;
        for (long k = 0; k < npts && rc == 0; k++) {
            const double ft = g->f0 + dir * g->step * (double)k;
            const long ramp_ms = lround(a->step_ramp_s * 1000.0);
            if (ramp_ms > 0 && fabs(ft - f_now) > 1e-12) {
                plant_prescribe_speed(pl, w2pi * f_now, w2pi * (ft - f_now) / (ramp_ms * 1e-3));
                rc = run_ms(pl, ramp_ms, NULL, a);
            }
            plant_prescribe_speed(pl, w2pi * ft, 0.0);
            f_now = ft;
            /* measurement window: whole revolutions, at least one */
            double win = a->measure_s;
            if (ft > 0.0) {
                win = fmax(1.0, floor(a->measure_s * ft)) / ft;
            }
            long meas_ms = lround(win * 1000.0);
            const long dwell_ms = lround(a->dwell_s * 1000.0);
            if (meas_ms > dwell_ms) {
                meas_ms = dwell_ms;
            }
            if (rc == 0) {
                rc = run_ms(pl, dwell_ms - meas_ms, NULL, a);
            }
            harm_t h = {0};
            const uint64_t c0 = pl->contact_steps;
            if (rc == 0) {
                rc = run_ms(pl, meas_ms, &h, a);
            }
            if (rc != 0) {
                break;
            }
            double amp[4];
            for (int i = 0; i < 4; i++) {
                amp[i] = h.n > 0 ? 2.0 * hypot(h.re[i], h.im[i]) / (double)h.n : NAN;
                if (!isfinite(amp[i])) {
                    fprintf(stderr, "%s: simulation error: amplitude at %.4f Hz not finite\n", PROG,
                            ft);
                    return RIG_EXIT_RUNTIME;
                }
            }
            fprintf(f, "%.4f,%.6f,%.6f,%.6e,%.6e,%.6e,%d,%llu\n", ft, amp[0] * 180.0 / PLANT_PI,
                    amp[1] * 180.0 / PLANT_PI, amp[2], amp[3], h.rel_b_max, h.contact ? 1 : 0,
                    (unsigned long long)(pl->contact_steps - c0));
        }
    }
    return rc;
}

static int run_linearise(plant_t *pl, const args_t *a, FILE *f)
{
    static double J[PLANT_NX][PLANT_NX];
    plant_prescribe_speed(pl, 2.0 * PLANT_PI * a->speed_hz, 0.0);
    plant_jacobian(pl, J);
    for (int i = 0; i < PLANT_NX; i++) {
        for (int j = 0; j < PLANT_NX; j++) {
            if (!isfinite(J[i][j])) {
                fprintf(stderr, "%s: simulation error: Jacobian d%s/d%s is not finite\n", PROG,
                        plant_state_name(i), plant_state_name(j));
                return RIG_EXIT_RUNTIME;
            }
        }
    }
    for (int j = 0; j < PLANT_NX; j++) {
        fprintf(f, "%s%s", j ? "," : "", plant_state_name(j));
    }
    fputc('\n', f);
    for (int i = 0; i < PLANT_NX; i++) {
        for (int j = 0; j < PLANT_NX; j++) {
            fprintf(f, "%s%.17g", j ? "," : "", J[i][j]);
        }
        fputc('\n', f);
    }
    return 0;
}

int main(int argc, char **argv)
{
    args_t a;
    int rc = parse_args(argc, argv, &a);
    if (rc != 0) {
        return rc;
    }
    static plant_params_t p;
    rc = setup_params(&a, &p);
    if (rc != 0) {
        return rc;
    }
    if (a.dump) {
        printf("# hil_plant parameters (config file format, hil_plant/README.md)\n");
        for (size_t i = 0; i < PLANT_N_PARAMS; i++) {
            double v = 0.0;
            (void)plant_params_get(&p, plant_param_name(i), &v);
            printf("%-24s = %.17g  # [%s] %s\n", plant_param_name(i), v, plant_param_unit(i),
                   plant_param_doc(i));
        }
        return cli_output_close(PROG, "stdout", "-", stdout) == 0 ? RIG_EXIT_OK : RIG_EXIT_RUNTIME;
    }
    static plant_t pl;
    plant_init(&pl, &p, a.temp_c, a.seed);
    if (pl.error != 0) {
        fprintf(stderr, "hil_plant_sim: %s\n", plant_last_error(&pl));
        return RIG_EXIT_USAGE;
    }
    plant_prescribe_air(&pl, PLANT_CHAMBER_A, a.temp_c);
    plant_prescribe_air(&pl, PLANT_CHAMBER_B, a.temp_c);
    for (int i = 0; i < a.n_faults; i++) {
        char err[PLANT_ERR_MSG_SIZE];
        if (plant_fault_inject(&pl, &a.faults[i], err, sizeof err) < 0) {
            fprintf(stderr, "hil_plant_sim: --fault: %s\n", err);
            return RIG_EXIT_USAGE;
        }
    }
    FILE *f = NULL;
    if (cli_output_open(PROG, "--out", a.out, &f) != 0) {
        return RIG_EXIT_USAGE;
    }
    if (a.sc == SC_SWEEP) {
        rc = run_sweep(&pl, &a, f);
    } else if (a.sc == SC_LINEARISE) {
        rc = run_linearise(&pl, &a, f);
    } else {
        rc = run_series(&pl, &a, f);
    }
    if (cli_output_close(PROG, "--out", a.out, f) != 0 && rc == 0) {
        rc = RIG_EXIT_RUNTIME;
    }
    return rc;
}
