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
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hil_plant/plant.h"
#include "hil_plant/plant_csv.h"
#include "rig_node.h"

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
    "  --temp-c T               initial temperature of air, springs, magnets (default 25)\n"
    "  --seed N                 plant noise seed (default 1)\n"
    "  --ambient-drift A:P      ambient = T_amb + A sin(2 pi t / P) (A degC, P s)\n"
    "  --fault SPEC             inject a plant fault (repeatable, at most 16):\n"
    "                           KIND[,key=value..] with start_s, duration_s, period_s, duty,\n"
    "                           e.g. encoder_stuck,start_s=3 (hil_plant/README.md lists the\n"
    "                           kinds). Bus kinds act on the plant's frames here: bus_silent\n"
    "                           and bus_loss drop them, bus_babble repeats the last\n"
    "                           PLANT_ENC_PROBE frame, clock_late/clock_frozen change their\n"
    "                           Tick. A tick whose closing frame is lost is stepped by the\n"
    "                           controller's own 1 ms clock. Onsets/ends go to stderr\n"
    "controller\n"
    "  --fault-mask HEX         faults that stop the rig (default: all; others = warnings)\n"
    "  --chamber-rate-up R      calibration: fastest rise of the chamber reference [K/s]\n"
    "                           (default 2; for experiments, e.g. with schedules)\n"
    "  --chamber-fast-tau S     calibration: time constant of the fast reference shaping\n"
    "                           of scheduled chambers [s] (default 1)\n"
    "  --chamber-fast-headroom U:D  calibration: fractions (0, 1] of the spare heater power\n"
    "                           (up) and of free cooling (down) it may use (default 0.8:1)\n"
    "  --schedule FILE          chamber set-point schedule in rig_host.schedule_planner's\n"
    "                           format: schedule.json (its \"schedule\" = ramp table and\n"
    "                           \"steady_schedule\" = steady table) or a CSV speed_hz,\n"
    "                           setpoint_degc (= ramp table). Sent from t = 1 ms as\n"
    "                           HOST_SCHED_ENTRY/COMMIT frames 20 ms apart, then ON for both\n"
    "                           chambers (the firmware validates it; see firmware/README.md)\n"
    "  --steady-schedule CSV    the steady table from a CSV (steady_schedule.csv)\n"
    "events (times in s, applied before the step at that time; repeatable, any order)\n"
    "  --at T:run:F:R           RUN to F Hz at R Hz/s        --at T:speed:F:R  new target\n"
    "  --at T:hold  --at T:stop  --at T:clear  --at T:estop (pressed for 0.1 s)\n"
    "  --at T:chambers:TA:TB    both chamber loops on at TA, TB degC\n"
    "  --at T:chambers-off      both chamber loops off\n"
    "  --at T:ambient:TAMB      plant ambient temperature steps to TAMB degC\n"
    "  --at T:schedule-on  --at T:schedule-off  --at T:schedule-clear   schedule control\n"
    "output\n"
    "  --duration-s D           simulated time (default 10)\n"
    "  --rate-hz R              CSV rows per second, divides 1000 (default 100)\n"
    "  --out PATH               CSV file, '-' = stdout (default '-')\n"
    "  --help\n"
    "\n"
    "Extra CSV columns: state, faults, warnings, speed_est_hz, speed_ref_hz, speed_target_hz,\n"
    "motor_voltage_V, motor_ff_V, duty_a, duty_b, tset_a_degc, tset_b_degc, tref_a_degc,\n"
    "tref_b_degc, tc_a_degc, tc_b_degc, vib_alpha_amp_rad, vib_beta_amp_rad, ambient_degc,\n"
    "rx_errors, plant_rx_errors, sched_on, sched_table (0 ramp, 1 steady), sched_index,\n"
    "sched_setpoint_degc, sched_rejected (status bit), sched_reject_count,\n"
    "sched_entry_errors, sched_committed.\n"
    "Exit status: 0 ok, 2 bad arguments, 3 simulation error.\n";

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
    EV_SCHED_CLEAR
} ev_kind_t;

typedef struct {
    long tick;
    ev_kind_t kind;
    double a, b;
} event_t;

typedef struct {
    const char *config;
    const char *params_file;
    const char *sets[MAX_SETS];
    int n_sets;
    double temp_c;
    unsigned long long seed;
    double drift_amp, drift_period;
    unsigned long fault_mask;
    event_t ev[MAX_EVENTS];
    int n_ev;
    double duration_s;
    double rate_hz;
    const char *out;
    const char *schedule;
    const char *steady_schedule;
    double rate_up;
    double fast_tau;
    double fast_up, fast_dn;
    plant_fault_t faults[PLANT_MAX_FAULTS];
    int n_faults;
} args_t;

static int bad(const char *what, const char *v)
{
    fprintf(stderr, "rig_sil: %s: '%s' (see --help)\n", what, v ? v : "(missing)");
    return 2;
}

static bool num(const char *s, double *v)
{
    char *end = NULL;
    errno = 0;
    *v = strtod(s, &end);
    return s[0] != '\0' && end != s && *end == '\0' && errno == 0 && isfinite(*v);
}

/* Parse "T:kind[:a[:b]]". */
static int parse_event(const char *s, event_t *e)
{
    char buf[128];
    if (strlen(s) >= sizeof buf) {
        return -1;
    }
    strcpy(buf, s);
    char *f[4] = {0};
    int n = 0;
    for (char *tok = strtok(buf, ":"); tok != NULL && n < 4; tok = strtok(NULL, ":")) {
        f[n++] = tok;
    }
    double t;
    if (n < 2 || !num(f[0], &t) || t < 0.0) {
        return -1;
    }
    e->tick = lround(t * 1000.0);
    e->a = e->b = 0.0;
    const struct {
        const char *name;
        ev_kind_t kind;
        int nargs;
    } kinds[] = {{"run", EV_RUN, 2},
                 {"speed", EV_SPEED, 2},
                 {"hold", EV_HOLD, 0},
                 {"stop", EV_STOP, 0},
                 {"clear", EV_CLEAR, 0},
                 {"estop", EV_ESTOP, 0},
                 {"chambers", EV_CHAMBERS, 2},
                 {"chambers-off", EV_CHAMBERS_OFF, 0},
                 {"ambient", EV_AMBIENT, 1},
                 {"schedule-on", EV_SCHED_ON, 0},
                 {"schedule-off", EV_SCHED_OFF, 0},
                 {"schedule-clear", EV_SCHED_CLEAR, 0}};
    for (size_t i = 0; i < sizeof kinds / sizeof kinds[0]; ++i) {
        if (strcmp(f[1], kinds[i].name) == 0) {
            if (n != 2 + kinds[i].nargs) {
                return -1;
            }
            e->kind = kinds[i].kind;
            if (kinds[i].nargs >= 1 && !num(f[2], &e->a)) {
                return -1;
            }
            if (kinds[i].nargs >= 2 && !num(f[3], &e->b)) {
                return -1;
            }
            return 0;
        }
    }
    return -1;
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
    for (int i = 1; i < argc; ++i) {
        const char *o = argv[i];
        const char *v = (i + 1 < argc) ? argv[i + 1] : NULL;
        double d;
        if (strcmp(o, "--help") == 0 || strcmp(o, "-h") == 0) {
            fputs(USAGE, stdout);
            exit(0);
        }
        if (v == NULL) {
            return bad("option needs a value", o);
        }
        ++i;
        if (strcmp(o, "--config") == 0) {
            a->config = v;
        } else if (strcmp(o, "--params") == 0) {
            a->params_file = v;
        } else if (strcmp(o, "--set") == 0) {
            if (a->n_sets >= MAX_SETS || strchr(v, '=') == NULL) {
                return bad("--set needs FIELD=VALUE", v);
            }
            a->sets[a->n_sets++] = v;
        } else if (strcmp(o, "--temp-c") == 0) {
            if (!num(v, &a->temp_c)) {
                return bad("--temp-c", v);
            }
        } else if (strcmp(o, "--seed") == 0) {
            char *end = NULL;
            errno = 0;
            a->seed = strtoull(v, &end, 0);
            if (*end != '\0' || errno != 0 || v[0] == '-') {
                return bad("--seed", v);
            }
        } else if (strcmp(o, "--ambient-drift") == 0) {
            if (sscanf(v, "%lf:%lf", &a->drift_amp, &a->drift_period) != 2 ||
                !(a->drift_period > 0.0) || !isfinite(a->drift_amp)) {
                return bad("--ambient-drift needs A:P with P > 0", v);
            }
        } else if (strcmp(o, "--fault-mask") == 0) {
            char *end = NULL;
            errno = 0;
            a->fault_mask = strtoul(v, &end, 16);
            if (*end != '\0' || errno != 0 || a->fault_mask > 0xFFFFFFFFuL) {
                return bad("--fault-mask", v);
            }
        } else if (strcmp(o, "--at") == 0) {
            if (a->n_ev >= MAX_EVENTS || parse_event(v, &a->ev[a->n_ev]) != 0) {
                return bad("--at needs T:EVENT[:ARGS] (see --help)", v);
            }
            ++a->n_ev;
        } else if (strcmp(o, "--duration-s") == 0) {
            if (!num(v, &d) || d <= 0.0 || d > 1e6) {
                return bad("--duration-s", v);
            }
            a->duration_s = d;
        } else if (strcmp(o, "--rate-hz") == 0) {
            if (!num(v, &d) || d <= 0.0 || d > 1000.0 ||
                fabs(1000.0 / d - round(1000.0 / d)) > 1e-9) {
                return bad("--rate-hz must divide 1000", v);
            }
            a->rate_hz = d;
        } else if (strcmp(o, "--out") == 0) {
            a->out = v;
        } else if (strcmp(o, "--chamber-rate-up") == 0) {
            if (!num(v, &a->rate_up) || a->rate_up <= 0.0 || a->rate_up > 100.0) {
                return bad("--chamber-rate-up needs 0 < R <= 100 K/s", v);
            }
        } else if (strcmp(o, "--chamber-fast-tau") == 0) {
            if (!num(v, &a->fast_tau) || a->fast_tau <= 0.0 || a->fast_tau > 100.0) {
                return bad("--chamber-fast-tau needs 0 < S <= 100 s", v);
            }
        } else if (strcmp(o, "--chamber-fast-headroom") == 0) {
            char hb[64];
            char *colon = strlen(v) < sizeof hb ? strchr(strcpy(hb, v), ':') : NULL;
            if (colon != NULL) {
                *colon = '\0';
            }
            if (colon == NULL || !num(hb, &a->fast_up) || !num(colon + 1, &a->fast_dn) ||
                a->fast_up <= 0.0 || a->fast_up > 1.0 || a->fast_dn <= 0.0 || a->fast_dn > 1.0) {
                return bad("--chamber-fast-headroom needs U:D with 0 < U, D <= 1", v);
            }
        } else if (strcmp(o, "--fault") == 0) {
            char err[PLANT_ERR_MSG_SIZE];
            if (a->n_faults >= PLANT_MAX_FAULTS) {
                return bad("--fault: at most 16 faults", v);
            }
            if (plant_fault_parse(v, &a->faults[a->n_faults], err, sizeof err) != PLANT_OK) {
                fprintf(stderr, "rig_sil: --fault '%s': %s\n", v, err);
                return 2;
            }
            ++a->n_faults;
        } else if (strcmp(o, "--schedule") == 0) {
            a->schedule = v;
        } else if (strcmp(o, "--steady-schedule") == 0) {
            a->steady_schedule = v;
        } else {
            --i;
            return bad("unknown option", o);
        }
    }
    return 0;
}

/* ---- schedule files (rig_host.schedule_planner's output) ---- */

typedef struct {
    int n;                             /* entries, 0 = no table */
    uint16_t mhz[TSCHED_MAX_ENTRIES];  /* [mHz] raw wire value */
    uint16_t cdeg[TSCHED_MAX_ENTRIES]; /* [0.01 degC] raw wire value */
} sil_table_t;

static int sched_err(const char *file, const char *what)
{
    fprintf(stderr, "rig_sil: schedule %s: %s\n", file, what);
    return 2;
}

/* Add one (speed, set-point) row, quantised to the wire's resolution. The wire's range is
 * checked here (rig_sil cannot send other values); every other rule is the firmware's. */
static int table_add(sil_table_t *t, double hz, double degc, const char *file)
{
    char msg[160];
    if (t->n >= (int)TSCHED_MAX_ENTRIES) {
        snprintf(msg, sizeof msg, "more than %u entries (the controller holds %u)",
                 TSCHED_MAX_ENTRIES, TSCHED_MAX_ENTRIES);
        return sched_err(file, msg);
    }
    if (!isfinite(hz) || hz < 0.0 || hz > 50.0 || !isfinite(degc) || degc < 20.0 || degc > 100.0) {
        snprintf(msg, sizeof msg,
                 "entry %d (%g Hz, %g degC) outside the wire range 0..50 Hz, 20..100 degC", t->n,
                 hz, degc);
        return sched_err(file, msg);
    }
    t->mhz[t->n] = (uint16_t)llround(hz * 1000.0);
    t->cdeg[t->n] = (uint16_t)llround(degc * 100.0);
    ++t->n;
    return 0;
}

static char *read_file(const char *path, const char **err)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        *err = strerror(errno);
        return NULL;
    }
    size_t cap = 4096, len = 0;
    char *buf = malloc(cap);
    while (buf != NULL) {
        const size_t got = fread(buf + len, 1, cap - len - 1, f);
        len += got;
        if (got == 0) {
            break;
        }
        if (len + 1 >= cap) {
            char *nb = cap < (1u << 24) ? realloc(buf, cap * 2) : NULL;
            if (nb == NULL) {
                free(buf);
                buf = NULL;
                break;
            }
            buf = nb;
            cap *= 2;
        }
    }
    const bool bad = ferror(f) != 0;
    fclose(f);
    if (buf == NULL || bad) {
        free(buf);
        *err = buf == NULL ? "file too large" : "read error";
        return NULL;
    }
    buf[len] = '\0';
    return buf;
}

/* CSV: a header naming speed_hz and setpoint_degc (any order), then one row per entry. */
static int parse_csv(const char *file, char *text, sil_table_t *t)
{
    int col_s = -1, col_t = -1, ncol = 0, line_no = 0;
    char *save = NULL;
    for (char *line = strtok_r(text, "\n", &save); line != NULL;
         line = strtok_r(NULL, "\n", &save)) {
        ++line_no;
        const size_t l = strlen(line);
        if (l > 0 && line[l - 1] == '\r') {
            line[l - 1] = '\0';
        }
        if (line[0] == '\0') {
            continue;
        }
        char *cells[8];
        int nc = 0;
        char *save2 = NULL;
        for (char *c = strtok_r(line, ",", &save2); c != NULL && nc < 8;
             c = strtok_r(NULL, ",", &save2)) {
            while (*c == ' ') {
                ++c;
            }
            cells[nc++] = c;
        }
        if (col_s < 0) {
            for (int i = 0; i < nc; ++i) {
                if (strcmp(cells[i], "speed_hz") == 0) {
                    col_s = i;
                } else if (strcmp(cells[i], "setpoint_degc") == 0) {
                    col_t = i;
                }
            }
            if (col_s < 0 || col_t < 0) {
                return sched_err(file, "CSV header must name speed_hz and setpoint_degc");
            }
            ncol = nc;
            continue;
        }
        double hz, degc;
        if (nc != ncol || !num(cells[col_s], &hz) || !num(cells[col_t], &degc)) {
            char msg[96];
            snprintf(msg, sizeof msg, "line %d: expected %d numeric columns", line_no, ncol);
            return sched_err(file, msg);
        }
        const int rc = table_add(t, hz, degc, file);
        if (rc != 0) {
            return rc;
        }
    }
    return t->n > 0 ? 0 : sched_err(file, "no entries");
}

/* A small JSON reader: enough to walk any document and pick out the planner's tables. */
typedef struct {
    const char *p;
    int depth;
} js_t;

static void js_ws(js_t *j)
{
    while (*j->p == ' ' || *j->p == '\t' || *j->p == '\n' || *j->p == '\r') {
        ++j->p;
    }
}

static bool js_lit(js_t *j, char c)
{
    js_ws(j);
    if (*j->p != c) {
        return false;
    }
    ++j->p;
    return true;
}

static bool js_string(js_t *j, char *out, size_t cap)
{
    if (!js_lit(j, '"')) {
        return false;
    }
    size_t k = 0;
    while (*j->p != '"') {
        char c = *j->p;
        if (c == '\0') {
            return false;
        }
        if (c == '\\') {
            ++j->p;
            if (*j->p == '\0') {
                return false;
            }
            c = *j->p == 'u' ? '?' : *j->p;
            if (*j->p == 'u') {
                for (int i = 0; i < 4; ++i) {
                    if (j->p[1] == '\0') {
                        return false;
                    }
                    ++j->p;
                }
            }
        }
        if (k + 1 < cap) {
            out[k++] = c;
        }
        ++j->p;
    }
    ++j->p;
    if (cap > 0) {
        out[k] = '\0';
    }
    return true;
}

static bool js_number(js_t *j, double *v)
{
    js_ws(j);
    char *end = NULL;
    *v = strtod(j->p, &end);
    if (end == j->p) {
        return false;
    }
    j->p = end;
    return true;
}

static bool js_skip(js_t *j)
{
    js_ws(j);
    if (++j->depth > 64) {
        return false;
    }
    bool ok = true;
    const char c = *j->p;
    if (c == '"') {
        ok = js_string(j, NULL, 0);
    } else if (c == '{' || c == '[') {
        const char close = c == '{' ? '}' : ']';
        ++j->p;
        if (!js_lit(j, close)) {
            do {
                if (c == '{' && (!js_string(j, NULL, 0) || !js_lit(j, ':'))) {
                    ok = false;
                    break;
                }
                if (!js_skip(j)) {
                    ok = false;
                    break;
                }
            } while (js_lit(j, ','));
            ok = ok && js_lit(j, close);
        }
    } else if (strncmp(j->p, "true", 4) == 0 || strncmp(j->p, "null", 4) == 0) {
        j->p += 4;
    } else if (strncmp(j->p, "false", 5) == 0) {
        j->p += 5;
    } else {
        double v;
        ok = js_number(j, &v);
    }
    --j->depth;
    return ok;
}

/* [ {"speed_hz": F, "setpoint_degc": T, ...}, ... ] */
static int js_table(js_t *j, sil_table_t *t, const char *file)
{
    if (!js_lit(j, '[')) {
        return sched_err(file, "a table must be a JSON array");
    }
    if (js_lit(j, ']')) {
        return 0;
    }
    do {
        if (!js_lit(j, '{')) {
            return sched_err(file, "a table entry must be an object");
        }
        double hz = NAN, degc = NAN;
        bool have_s = false, have_t = false;
        if (!js_lit(j, '}')) {
            do {
                char key[32];
                if (!js_string(j, key, sizeof key) || !js_lit(j, ':')) {
                    return sched_err(file, "bad JSON object");
                }
                if (strcmp(key, "speed_hz") == 0) {
                    have_s = js_number(j, &hz);
                    if (!have_s) {
                        return sched_err(file, "speed_hz must be a number");
                    }
                } else if (strcmp(key, "setpoint_degc") == 0) {
                    have_t = js_number(j, &degc);
                    if (!have_t) {
                        return sched_err(file, "setpoint_degc must be a number");
                    }
                } else if (!js_skip(j)) {
                    return sched_err(file, "bad JSON value");
                }
            } while (js_lit(j, ','));
            if (!js_lit(j, '}')) {
                return sched_err(file, "bad JSON object");
            }
        }
        if (!have_s || !have_t) {
            return sched_err(file, "an entry needs speed_hz and setpoint_degc");
        }
        const int rc = table_add(t, hz, degc, file);
        if (rc != 0) {
            return rc;
        }
    } while (js_lit(j, ','));
    return js_lit(j, ']') ? 0 : sched_err(file, "bad JSON array");
}

static int parse_json(const char *file, const char *text, sil_table_t *ramp, sil_table_t *steady)
{
    js_t j = {.p = text};
    if (!js_lit(&j, '{')) {
        return sched_err(file, "JSON document must be an object");
    }
    bool found = false;
    if (!js_lit(&j, '}')) {
        do {
            char key[64];
            if (!js_string(&j, key, sizeof key) || !js_lit(&j, ':')) {
                return sched_err(file, "bad JSON object");
            }
            if (strcmp(key, "schedule") == 0 || strcmp(key, "steady_schedule") == 0) {
                const int rc = js_table(&j, key[0] == 's' && key[1] == 'c' ? ramp : steady, file);
                if (rc != 0) {
                    return rc;
                }
                found = true;
            } else if (!js_skip(&j)) {
                return sched_err(file, "bad JSON value");
            }
        } while (js_lit(&j, ','));
        if (!js_lit(&j, '}')) {
            return sched_err(file, "bad JSON object");
        }
    }
    js_ws(&j);
    if (*j.p != '\0') {
        return sched_err(file, "trailing data after the JSON document");
    }
    if (!found || (ramp->n == 0 && steady->n == 0)) {
        return sched_err(file, "no \"schedule\" or \"steady_schedule\" table");
    }
    return 0;
}

static bool ends_with(const char *s, const char *suffix)
{
    const size_t a = strlen(s), b = strlen(suffix);
    return a >= b && strcmp(s + a - b, suffix) == 0;
}

/* Load --schedule (JSON: both tables; CSV: ramp) and --steady-schedule (CSV). */
static int load_schedules(const args_t *a, sil_table_t *ramp, sil_table_t *steady)
{
    *ramp = (sil_table_t){0};
    *steady = (sil_table_t){0};
    const char *files[2] = {a->schedule, a->steady_schedule};
    for (int k = 0; k < 2; ++k) {
        if (files[k] == NULL) {
            continue;
        }
        const char *err = NULL;
        char *text = read_file(files[k], &err);
        if (text == NULL) {
            return sched_err(files[k], err);
        }
        int rc;
        if (k == 0 && ends_with(files[k], ".json")) {
            rc = parse_json(files[k], text, ramp, steady);
        } else {
            sil_table_t *t = k == 0 ? ramp : steady;
            *t = (sil_table_t){0};
            rc = parse_csv(files[k], text, t);
        }
        free(text);
        if (rc != 0) {
            return rc;
        }
    }
    return 0;
}

/* ---- the simulated bus: the controller's transmit hook decodes into plant actuators ---- */

typedef struct {
    rig_e2e_rx_t rx; /* the plant side's receiver */
    plant_actuators_t act;
    bool drive_enable;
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
               "sched_rejected,sched_reject_count,sched_entry_errors,sched_committed\n");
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
    fprintf(f, ",%d,%u,%u,%.2f,%d,%lu,%lu,%lu\n", s->on ? 1 : 0, (unsigned)s->active,
            (unsigned)s->index, (double)s->setpoint_degc, s->rejected_flag ? 1 : 0,
            (unsigned long)s->rejected, (unsigned long)s->entry_errors,
            (unsigned long)s->committed);
}

/* ---- host frames from the scenario events ---- */

typedef struct {
    uint8_t alive_estop, alive_cmd, alive_sp, alive_se, alive_sc;
    long estop_until;
} host_t;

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
    const sil_table_t *tab[TSCHED_N_TABLES];
    sched_msg_t msg[TSCHED_N_TABLES * (TSCHED_MAX_ENTRIES + 1u) + 1u];
    int n, next;
} sched_script_t;

static void script_init(sched_script_t *sc, const sil_table_t *ramp, const sil_table_t *steady)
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

static uint16_t table_checksum(const sil_table_t *t, uint8_t table)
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
    const sil_table_t *t = sc->tab[m->table];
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
        return 2;
    }
    for (int i = 0; i < a->n_sets; ++i) {
        char field[96];
        const char *eq = strchr(a->sets[i], '=');
        const size_t len = (size_t)(eq - a->sets[i]);
        double v;
        if (len == 0 || len >= sizeof field || !num(eq + 1, &v)) {
            return bad("--set needs FIELD=VALUE", a->sets[i]);
        }
        memcpy(field, a->sets[i], len);
        field[len] = '\0';
        if (plant_params_set(p, field, v) != PLANT_OK) {
            return bad("--set: unknown plant parameter or bad value", a->sets[i]);
        }
    }
    if (plant_params_validate(p, err, sizeof err) != PLANT_OK) {
        fprintf(stderr, "rig_sil: plant parameters: %s\n", err);
        return 2;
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
    static sil_table_t sched_tab[TSCHED_N_TABLES];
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
        return 3;
    }
    for (int i = 0; i < a.n_faults; ++i) {
        char err[PLANT_ERR_MSG_SIZE];
        if (plant_fault_inject(&pl, &a.faults[i], err, sizeof err) < 0) {
            fprintf(stderr, "rig_sil: --fault: %s\n", err);
            return 2;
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
        return 3;
    }

    FILE *f = strcmp(a.out, "-") == 0 ? stdout : fopen(a.out, "w");
    if (f == NULL) {
        fprintf(stderr, "rig_sil: cannot write %s: %s\n", a.out, strerror(errno));
        return 2;
    }
    header(f);

    host_t host = {.estop_until = -1};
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
        if (plant_step_1ms(&pl, &bus.act, &y) != PLANT_OK) {
            fprintf(stderr, "rig_sil: simulation error at t = %.3f s: %s\n", (double)k * 1e-3,
                    plant_last_error(&pl));
            rc = 3;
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
                                .accel_y_m_s2 = (float)y.accel_y_m_s2};
        rig_pack_accel(&ac, &al_acc, buf);
        plant_frame(&node, &pl, &bf, RIG_ID_PLANT_ACCEL, buf, now);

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
    if (f != stdout) {
        fclose(f);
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
    return rc;
}
