/* Fault injection: kinds, spec syntax, time patterns and effects (hil_plant/fault.h). */
#include "fault_impl.h"
#include "hil_plant/plant.h"
#include "hil_plant/rng.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Target of a kind's index. */
enum { TGT_NONE = 0, TGT_AXIS, TGT_CHAMBER, TGT_CHAMBER_ALL, TGT_SPRING };

typedef struct {
    const char *name;
    int target;     /* TGT_* */
    const char *v1; /* spec key of value ("" none) */
    double v1_def, v1_lo, v1_hi;
    const char *v2; /* spec key of value2 ("" none) */
    double v2_def, v2_lo, v2_hi;
} kind_info_t;

#define NO_V "", 0.0, 0.0, 0.0

static const kind_info_t KINDS[PLANT_FAULT_N_KINDS] = {
    [PLANT_FAULT_NONE] = {"none", TGT_NONE, NO_V, NO_V},
    [PLANT_FAULT_ENCODER_STUCK] = {"encoder_stuck", TGT_NONE, NO_V, NO_V},
    [PLANT_FAULT_ENCODER_LOST] = {"encoder_lost", TGT_NONE, "fraction", 0.5, 1e-6, 1.0, NO_V},
    [PLANT_FAULT_ENCODER_SIGN] = {"encoder_sign", TGT_NONE, NO_V, NO_V},
    [PLANT_FAULT_ENCODER_JUMP] = {"encoder_jump", TGT_NONE, "counts", 500.0, -1e6, 1e6, NO_V},
    [PLANT_FAULT_PROBE_STUCK] = {"probe_stuck", TGT_AXIS, NO_V, NO_V},
    [PLANT_FAULT_PROBE_OFFSET] = {"probe_offset", TGT_AXIS, "offset_m", 2e-4, -2e-3, 2e-3, NO_V},
    [PLANT_FAULT_PROBE_SATURATE] = {"probe_saturate", TGT_AXIS, "sign", 1.0, -1.0, 1.0, NO_V},
    [PLANT_FAULT_PROBE_NOISE] = {"probe_noise", TGT_AXIS, "sigma_m", 1e-4, 0.0, 1e-3, NO_V},
    [PLANT_FAULT_ACCEL_STUCK] = {"accel_stuck", TGT_AXIS, NO_V, NO_V},
    [PLANT_FAULT_ACCEL_OFFSET] = {"accel_offset", TGT_AXIS, "offset_m_s2", 5.0, -500.0, 500.0,
                                  NO_V},
    [PLANT_FAULT_TC_DETACHED] = {"tc_detached", TGT_CHAMBER, "ambient_weight", 0.7, 0.0, 1.0,
                                 "tau_s", 20.0, 0.01, 1e4},
    [PLANT_FAULT_TC_STUCK] = {"tc_stuck", TGT_CHAMBER, NO_V, NO_V},
    [PLANT_FAULT_TC_OFFSET] = {"tc_offset", TGT_CHAMBER, "offset_degc", -10.0, -100.0, 100.0,
                               "drift_degc_s", 0.0, -10.0, 10.0},
    [PLANT_FAULT_TC_OPEN] = {"tc_open", TGT_CHAMBER, NO_V, NO_V},
    [PLANT_FAULT_HEATER_OPEN] = {"heater_open", TGT_CHAMBER_ALL, NO_V, NO_V},
    [PLANT_FAULT_HEATER_WELDED] = {"heater_welded", TGT_CHAMBER_ALL, NO_V, NO_V},
    [PLANT_FAULT_MOTOR_OPEN] = {"motor_open", TGT_NONE, NO_V, NO_V},
    [PLANT_FAULT_MOTOR_SHORT] = {"motor_short", TGT_NONE, "turns", 0.5, 1e-3, 0.9, NO_V},
    [PLANT_FAULT_MOTOR_LOAD] = {"motor_load", TGT_NONE, "torque_N_m", 0.5, 0.0, 10.0, NO_V},
    [PLANT_FAULT_COUPLING_SLIP] = {"coupling_slip", TGT_NONE, "torque_N_m", 0.01, 0.0, 10.0, NO_V},
    [PLANT_FAULT_IMBALANCE] = {"imbalance", TGT_NONE, "imbalance_kg_m2", 30e-6, 0.0, 1e-3,
                               "phase_rad", 0.0, -10.0, 10.0},
    [PLANT_FAULT_SPRING_BROKEN] = {"spring_broken", TGT_SPRING, NO_V, NO_V},
    [PLANT_FAULT_RUB] = {"rub", TGT_NONE, "clearance_m", 3e-4, 1e-6, 1e-2, NO_V},
    [PLANT_FAULT_BUS_SILENT] = {"bus_silent", TGT_NONE, NO_V, NO_V},
    [PLANT_FAULT_BUS_BABBLE] = {"bus_babble", TGT_NONE, "frames", 8.0, 1.0, 64.0, NO_V},
    [PLANT_FAULT_BUS_LOSS] = {"bus_loss", TGT_NONE, "fraction", 0.5, 1e-6, 1.0, NO_V},
    [PLANT_FAULT_CLOCK_LATE] = {"clock_late", TGT_NONE, "lag_ticks", 20.0, 1.0, 30000.0, NO_V},
    [PLANT_FAULT_CLOCK_FROZEN] = {"clock_frozen", TGT_NONE, NO_V, NO_V},
    [PLANT_FAULT_CURRENT_STUCK] = {"current_stuck", TGT_NONE, NO_V, NO_V},
    [PLANT_FAULT_CURRENT_OFFSET] = {"current_offset", TGT_NONE, "offset_A", 1.0, -20.0, 20.0, NO_V},
};

static const char *const SPRING_NAMES[PLANT_N_SPRINGS] = {"neg_x", "pos_x", "neg_y", "pos_y"};

static void say(char *err, size_t err_size, const char *fmt, const char *a, const char *b)
{
    if (err != NULL && err_size > 0) {
        snprintf(err, err_size, fmt, a, b);
    }
}

const char *plant_fault_kind_name(int kind)
{
    return (kind > PLANT_FAULT_NONE && kind < PLANT_FAULT_N_KINDS) ? KINDS[kind].name : NULL;
}

int plant_fault_kind_from_name(const char *name)
{
    for (int k = 1; k < PLANT_FAULT_N_KINDS; k++) {
        if (name != NULL && strcmp(name, KINDS[k].name) == 0) {
            return k;
        }
    }
    return PLANT_ENOENT;
}

int plant_fault_default(int kind, plant_fault_t *f)
{
    if (plant_fault_kind_name(kind) == NULL) {
        return PLANT_ENOENT;
    }
    const kind_info_t *k = &KINDS[kind];
    *f = (plant_fault_t){.kind = kind,
                         .index = (k->target == TGT_CHAMBER_ALL || k->target == TGT_AXIS) ? -1
                                  : k->target == TGT_NONE                                 ? -1
                                                                                          : 0,
                         .value = k->v1_def,
                         .value2 = k->v2_def,
                         .duty = 1.0};
    return PLANT_OK;
}

int plant_fault_check(const plant_fault_t *f, char *err, size_t err_size)
{
    const char *name = plant_fault_kind_name(f->kind);
    if (name == NULL) {
        say(err, err_size, "unknown fault kind%s%s", "", "");
        return PLANT_EINVAL;
    }
    const kind_info_t *k = &KINDS[f->kind];
    bool idx_ok;
    switch (k->target) {
    case TGT_AXIS:
    case TGT_CHAMBER_ALL:
        idx_ok = f->index >= -1 && f->index <= 1;
        break;
    case TGT_CHAMBER:
        idx_ok = f->index == 0 || f->index == 1;
        break;
    case TGT_SPRING:
        idx_ok = f->index >= 0 && f->index < PLANT_N_SPRINGS;
        break;
    default:
        idx_ok = f->index == -1 || f->index == 0;
        break;
    }
    if (!idx_ok) {
        say(err, err_size, "%s: index out of range for this kind%s", name, "");
        return PLANT_EINVAL;
    }
    const double v[2] = {f->value, f->value2};
    const char *keys[2] = {k->v1, k->v2};
    const double lo[2] = {k->v1_lo, k->v2_lo}, hi[2] = {k->v1_hi, k->v2_hi};
    for (int i = 0; i < 2; i++) {
        if (!isfinite(v[i])) {
            say(err, err_size, "%s: parameter not finite%s", name, "");
            return PLANT_EINVAL;
        }
        if (keys[i][0] != '\0' && (v[i] < lo[i] || v[i] > hi[i])) {
            char range[64];
            snprintf(range, sizeof range, "%g..%g", lo[i], hi[i]);
            char what[96];
            snprintf(what, sizeof what, "%s: %s outside", name, keys[i]);
            say(err, err_size, "%s %s", what, range);
            return PLANT_EINVAL;
        }
    }
    if (f->kind == PLANT_FAULT_PROBE_SATURATE && f->value == 0.0) {
        say(err, err_size, "%s: sign must be -1 or 1%s", name, "");
        return PLANT_EINVAL;
    }
    if (!isfinite(f->start_s) || f->start_s < 0.0 || f->start_s > 1e7 || !isfinite(f->duration_s) ||
        f->duration_s < 0.0 || f->duration_s > 1e7 || !isfinite(f->period_s) || f->period_s < 0.0 ||
        f->period_s > 1e7) {
        say(err, err_size, "%s: start_s, duration_s, period_s must be 0..1e7 s%s", name, "");
        return PLANT_EINVAL;
    }
    if (f->period_s > 0.0 && (!(f->duty > 0.0) || f->duty > 1.0 || f->period_s < 2e-3)) {
        say(err, err_size, "%s: intermittent needs period_s >= 0.002 and duty in (0, 1]%s", name,
            "");
        return PLANT_EINVAL;
    }
    return PLANT_OK;
}

static bool parse_num(const char *s, double *v)
{
    char *end = NULL;
    errno = 0;
    *v = strtod(s, &end);
    return s[0] != '\0' && end != s && *end == '\0' && errno == 0 && isfinite(*v);
}

/* index from a named target: chamber=a|b, axis=x|y|both, spring=neg_x.. */
static int parse_target(const char *key, const char *val, int *index)
{
    if (strcmp(key, "chamber") == 0) {
        *index = strcmp(val, "a") == 0      ? 0
                 : strcmp(val, "b") == 0    ? 1
                 : strcmp(val, "both") == 0 ? -1
                                            : -2;
    } else if (strcmp(key, "axis") == 0) {
        *index = strcmp(val, "x") == 0      ? 0
                 : strcmp(val, "y") == 0    ? 1
                 : strcmp(val, "both") == 0 ? -1
                                            : -2;
    } else if (strcmp(key, "spring") == 0) {
        *index = -2;
        for (int i = 0; i < PLANT_N_SPRINGS; i++) {
            if (strcmp(val, SPRING_NAMES[i]) == 0) {
                *index = i;
            }
        }
    } else {
        return 1; /* not a target key */
    }
    return *index == -2 ? -1 : 0;
}

int plant_fault_parse(const char *spec, plant_fault_t *f, char *err, size_t err_size)
{
    char buf[PLANT_FAULT_SPEC_SIZE];
    if (spec == NULL || strlen(spec) >= sizeof buf) {
        say(err, err_size, "fault spec missing or longer than %s characters%s", "191", "");
        return PLANT_EINVAL;
    }
    strcpy(buf, spec);
    char *save = NULL;
    char *tok = strtok_r(buf, ",", &save);
    const int kind = plant_fault_kind_from_name(tok);
    if (kind < 0) {
        say(err, err_size, "unknown fault kind '%s' (hil_plant/README.md lists them)%s",
            tok != NULL ? tok : "", "");
        return PLANT_ENOENT;
    }
    plant_fault_default(kind, f);
    const kind_info_t *k = &KINDS[kind];
    for (tok = strtok_r(NULL, ",", &save); tok != NULL; tok = strtok_r(NULL, ",", &save)) {
        char *eq = strchr(tok, '=');
        if (eq == NULL) {
            say(err, err_size, "'%s' is not key=value%s", tok, "");
            return PLANT_EINVAL;
        }
        *eq = '\0';
        const char *key = tok, *val = eq + 1;
        const int t = parse_target(key, val, &f->index);
        if (t < 0) {
            say(err, err_size, "%s: bad target '%s'", key, val);
            return PLANT_EINVAL;
        }
        if (t == 0) {
            continue;
        }
        double v;
        if (!parse_num(val, &v)) {
            say(err, err_size, "%s: '%s' is not a number", key, val);
            return PLANT_EINVAL;
        }
        if (strcmp(key, "index") == 0) {
            if (v != floor(v) || v < -1.0 || v > 3.0) {
                say(err, err_size, "index: '%s' is not -1..3%s", val, "");
                return PLANT_EINVAL;
            }
            f->index = (int)v;
        } else if (strcmp(key, "value") == 0 || (k->v1[0] != '\0' && strcmp(key, k->v1) == 0)) {
            f->value = v;
        } else if (strcmp(key, "value2") == 0 || (k->v2[0] != '\0' && strcmp(key, k->v2) == 0)) {
            f->value2 = v;
        } else if (strcmp(key, "start_s") == 0) {
            f->start_s = v;
        } else if (strcmp(key, "duration_s") == 0) {
            f->duration_s = v;
        } else if (strcmp(key, "period_s") == 0) {
            f->period_s = v;
        } else if (strcmp(key, "duty") == 0) {
            f->duty = v;
        } else {
            say(err, err_size, "%s: unknown key '%s'", k->name, key);
            return PLANT_ENOENT;
        }
    }
    return plant_fault_check(f, err, err_size);
}

/* Shortest of %.15g / %.17g that reads back to v. */
static const char *num_text(double v, char *buf, size_t size)
{
    snprintf(buf, size, "%.15g", v);
    if (strtod(buf, NULL) != v) {
        snprintf(buf, size, "%.17g", v);
    }
    return buf;
}

int plant_fault_format(const plant_fault_t *f, char *buf, size_t size)
{
    char a[32], b[32];
    const char *name = plant_fault_kind_name(f->kind);
    if (name == NULL || buf == NULL || size == 0) {
        return PLANT_EINVAL;
    }
    const kind_info_t *k = &KINDS[f->kind];
    int n = snprintf(buf, size, "%s,index=%d", name, f->index);
    if (k->v1[0] != '\0' && n >= 0 && (size_t)n < size) {
        n += snprintf(buf + n, size - (size_t)n, ",%s=%s", k->v1, num_text(f->value, a, sizeof a));
    }
    if (k->v2[0] != '\0' && n >= 0 && (size_t)n < size) {
        n += snprintf(buf + n, size - (size_t)n, ",%s=%s", k->v2, num_text(f->value2, a, sizeof a));
    }
    if (n >= 0 && (size_t)n < size) {
        n += snprintf(buf + n, size - (size_t)n, ",start_s=%s,duration_s=%s",
                      num_text(f->start_s, a, sizeof a), num_text(f->duration_s, b, sizeof b));
    }
    if (f->period_s > 0.0 && n >= 0 && (size_t)n < size) {
        n +=
            snprintf(buf + n, size - (size_t)n, ",period_s=%.17g,duty=%.17g", f->period_s, f->duty);
    }
    return (n < 0 || (size_t)n >= size) ? PLANT_EINVAL : n;
}

/* ---- the plant side ---------------------------------------------------------------------- */

static void effects_neutral(const plant_t *pl, plant_fault_effects_t *fx)
{
    const plant_params_t *p = &pl->p;
    for (int c = 0; c < PLANT_N_CHAMBERS; c++) {
        fx->heater[c] = -1;
    }
    fx->motor_open = false;
    fx->motor_R_ohm = p->motor_R_ohm;
    fx->motor_kt_N_m_A = p->motor_kt_N_m_A;
    fx->motor_ke_V_s_rad = p->motor_ke_V_s_rad;
    fx->motor_Ril_V = p->motor_R_ohm * p->motor_ilim_A;
    fx->load_torque_N_m = 0.0;
    fx->slip_torque_N_m = INFINITY;
    fx->imb_kg_m2 = p->u_imb_kg_m2;
    for (int i = 0; i < PLANT_N_SPRINGS; i++) {
        fx->spring_gain[i] = 1.0;
    }
    fx->clearance_m = p->contact_clearance_m;
}

void plant_fault_init(plant_t *pl, uint64_t seed)
{
    memset(pl->fault, 0, sizeof pl->fault);
    pl->n_faults_used = 0;
    pl->fault_active = 0;
    effects_neutral(pl, &pl->fx);
    plant_rng_seed(pl->fault_rng, seed ^ 0x6661756C74ull); /* "fault" */
    pl->fault_gauss_have = false;
    pl->enc_have_prev = false;
    pl->enc_offset = 0;
    pl->n_events = pl->event_head = 0;
    pl->event_seq = 0;
    pl->events_dropped = 0;
}

static int64_t period_index(const plant_t *pl)
{
    return pl->substeps > 0 ? (int64_t)(pl->steps / (uint64_t)pl->substeps) : 0;
}

static void record(plant_t *pl, int slot, bool onset, int64_t period_ms)
{
    if (pl->n_events >= PLANT_FAULT_EVENT_QUEUE) {
        pl->events_dropped++;
        pl->event_seq++;
        return;
    }
    const int pos = (pl->event_head + pl->n_events) % PLANT_FAULT_EVENT_QUEUE;
    pl->events[pos] = (plant_fault_event_t){.slot = slot,
                                            .kind = pl->fault[slot].f.kind,
                                            .index = pl->fault[slot].f.index,
                                            .onset = onset,
                                            .t_s = (double)period_ms * 1e-3,
                                            .seq = pl->event_seq++};
    pl->n_events++;
}

int plant_fault_inject(plant_t *pl, const plant_fault_t *f, char *err, size_t err_size)
{
    if (!pl->initialised || pl->error != 0) {
        say(err, err_size, "plant not initialised or in its error state%s%s", "", "");
        return PLANT_EINVAL;
    }
    const int rc = plant_fault_check(f, err, err_size);
    if (rc != PLANT_OK) {
        return rc;
    }
    if (f->kind == PLANT_FAULT_RUB && f->value >= pl->p.contact_clearance_m) {
        say(err, err_size, "rub: clearance_m must be below the parameter contact_clearance_m%s%s",
            "", "");
        return PLANT_EINVAL;
    }
    for (int s = 0; s < PLANT_MAX_FAULTS; s++) {
        plant_fault_slot_t *sl = &pl->fault[s];
        if (sl->used) {
            continue;
        }
        memset(sl, 0, sizeof *sl);
        sl->f = *f;
        sl->used = true;
        sl->start_ms = llround(f->start_s * 1000.0);
        const int64_t now = period_index(pl);
        if (sl->start_ms < now) {
            sl->start_ms = now;
        }
        sl->end_ms =
            f->duration_s > 0.0 ? sl->start_ms + llround(f->duration_s * 1000.0) : INT64_MAX;
        sl->period_ms = f->period_s > 0.0 ? llround(f->period_s * 1000.0) : 0;
        sl->on_ms = sl->period_ms > 0 ? llround(f->duty * (double)sl->period_ms) : 0;
        if (sl->period_ms > 0 && sl->on_ms < 1) {
            sl->on_ms = 1;
        }
        pl->n_faults_used++;
        return s;
    }
    say(err, err_size, "all %s fault slots in use%s", "16", "");
    return PLANT_ENOENT;
}

/* Effects of the active faults on the physics; kinds active bit set. */
static void recompute_effects(plant_t *pl)
{
    const plant_params_t *p = &pl->p;
    plant_fault_effects_t fx;
    effects_neutral(pl, &fx);
    uint64_t bits = 0;
    double imb_x = p->u_imb_kg_m2 * cos(p->phi_u_rad), imb_y = p->u_imb_kg_m2 * sin(p->phi_u_rad);
    bool imb = false;
    double short_turns = 0.0;
    for (int s = 0; s < PLANT_MAX_FAULTS; s++) {
        const plant_fault_slot_t *sl = &pl->fault[s];
        if (!sl->used || !sl->active) {
            continue;
        }
        const plant_fault_t *f = &sl->f;
        bits |= 1ull << f->kind;
        switch (f->kind) {
        case PLANT_FAULT_HEATER_OPEN:
        case PLANT_FAULT_HEATER_WELDED:
            for (int c = 0; c < PLANT_N_CHAMBERS; c++) {
                if (f->index < 0 || f->index == c) {
                    /* welded wins over open when both are injected: the worse case */
                    const int h = f->kind == PLANT_FAULT_HEATER_WELDED ? 1 : 0;
                    fx.heater[c] = fx.heater[c] > h ? fx.heater[c] : h;
                }
            }
            break;
        case PLANT_FAULT_MOTOR_OPEN:
            fx.motor_open = true;
            break;
        case PLANT_FAULT_MOTOR_SHORT:
            short_turns = fmax(short_turns, f->value);
            break;
        case PLANT_FAULT_MOTOR_LOAD:
            fx.load_torque_N_m += f->value;
            break;
        case PLANT_FAULT_COUPLING_SLIP:
            fx.slip_torque_N_m = fmin(fx.slip_torque_N_m, f->value);
            break;
        case PLANT_FAULT_IMBALANCE:
            imb_x += f->value * cos(f->value2);
            imb_y += f->value * sin(f->value2);
            imb = true;
            break;
        case PLANT_FAULT_SPRING_BROKEN:
            fx.spring_gain[f->index] = 0.0;
            break;
        case PLANT_FAULT_RUB:
            fx.clearance_m = fmin(fx.clearance_m, f->value);
            break;
        default:
            break;
        }
    }
    if (short_turns > 0.0) {
        const double keep = 1.0 - short_turns;
        fx.motor_R_ohm = p->motor_R_ohm * keep;
        fx.motor_kt_N_m_A = p->motor_kt_N_m_A * keep;
        fx.motor_ke_V_s_rad = p->motor_ke_V_s_rad * keep;
        fx.motor_Ril_V = fx.motor_R_ohm * p->motor_ilim_A;
    }
    /* the imbalance phase: the unfaulted plant keeps its own cos/sin(phi_u) bit for bit */
    if (imb) {
        fx.imb_kg_m2 = hypot(imb_x, imb_y);
        const double ph = atan2(imb_y, imb_x);
        pl->cphi[0] = cos(ph);
        pl->sphi[0] = sin(ph);
    } else {
        pl->cphi[0] = cos(p->phi_u_rad);
        pl->sphi[0] = sin(p->phi_u_rad);
    }
    pl->fx = fx;
    pl->fault_active = bits;
}

static bool pattern_active(const plant_fault_slot_t *sl, int64_t t_ms)
{
    if (t_ms < sl->start_ms || t_ms >= sl->end_ms) {
        return false;
    }
    return sl->period_ms == 0 || (t_ms - sl->start_ms) % sl->period_ms < sl->on_ms;
}

/* Readings frozen at an onset: from the last sample given out. */
static void capture_hold(plant_t *pl, plant_fault_slot_t *sl)
{
    const plant_sensors_t *y = &pl->last_y;
    switch (sl->f.kind) {
    case PLANT_FAULT_PROBE_STUCK:
        sl->hold[0] = y->probe_x_m;
        sl->hold[1] = y->probe_y_m;
        break;
    case PLANT_FAULT_ACCEL_STUCK:
        sl->hold[0] = y->accel_x_m_s2;
        sl->hold[1] = y->accel_y_m_s2;
        break;
    case PLANT_FAULT_TC_STUCK:
        sl->hold[0] = y->tc_a_degc;
        sl->hold[1] = y->tc_b_degc;
        break;
    case PLANT_FAULT_CURRENT_STUCK:
        sl->hold[0] = y->motor_current_A;
        break;
    case PLANT_FAULT_TC_DETACHED:
        sl->lag_degc = pl->x[PLANT_X_TC + sl->f.index];
        break;
    case PLANT_FAULT_ENCODER_JUMP:
        pl->enc_offset += (int64_t)llround(sl->f.value);
        break;
    default:
        break;
    }
}

void plant_fault_begin_period(plant_t *pl, int64_t period_ms)
{
    if (pl->n_faults_used == 0) {
        return;
    }
    bool changed = false;
    for (int s = 0; s < PLANT_MAX_FAULTS; s++) {
        plant_fault_slot_t *sl = &pl->fault[s];
        if (!sl->used) {
            continue;
        }
        const bool now = pattern_active(sl, period_ms);
        if (now != sl->active) {
            sl->active = now;
            changed = true;
            if (now) {
                sl->onset_ms = period_ms;
                capture_hold(pl, sl);
            }
            record(pl, s, now, period_ms);
        }
        if (!now && period_ms >= sl->end_ms) {
            sl->used = false; /* window over: the slot is free again */
            pl->n_faults_used--;
        }
    }
    if (changed) {
        recompute_effects(pl);
        if (pl->fx.motor_open) {
            pl->x[PLANT_X_CURRENT] = 0.0; /* the open armature carries no current */
        }
    }
}

int plant_fault_clear(plant_t *pl, int id)
{
    if (id >= PLANT_MAX_FAULTS || (id >= 0 && !pl->fault[id].used)) {
        return PLANT_EINVAL;
    }
    const int64_t now = period_index(pl);
    for (int s = 0; s < PLANT_MAX_FAULTS; s++) {
        plant_fault_slot_t *sl = &pl->fault[s];
        if (!sl->used || (id >= 0 && s != id)) {
            continue;
        }
        if (sl->active) {
            sl->active = false;
            record(pl, s, false, now);
        }
        sl->used = false;
        pl->n_faults_used--;
    }
    recompute_effects(pl);
    pl->truth.fault_active = pl->fault_active;
    return PLANT_OK;
}

size_t plant_fault_events(plant_t *pl, plant_fault_event_t *out, size_t cap)
{
    size_t n = 0;
    while (n < cap && pl->n_events > 0) {
        out[n++] = pl->events[pl->event_head];
        pl->event_head = (pl->event_head + 1) % PLANT_FAULT_EVENT_QUEUE;
        pl->n_events--;
    }
    return n;
}

void plant_fault_bus(const plant_t *pl, plant_bus_fault_t *out)
{
    memset(out, 0, sizeof *out);
    if ((pl->fault_active & ((1ull << PLANT_FAULT_BUS_SILENT) | (1ull << PLANT_FAULT_BUS_BABBLE) |
                             (1ull << PLANT_FAULT_BUS_LOSS) | (1ull << PLANT_FAULT_CLOCK_LATE) |
                             (1ull << PLANT_FAULT_CLOCK_FROZEN))) == 0) {
        return;
    }
    /* the period just simulated: its index is one less than the count now */
    const int64_t last = period_index(pl) - 1;
    for (int s = 0; s < PLANT_MAX_FAULTS; s++) {
        const plant_fault_slot_t *sl = &pl->fault[s];
        if (!sl->used || !sl->active) {
            continue;
        }
        switch (sl->f.kind) {
        case PLANT_FAULT_BUS_SILENT:
            out->silent = true;
            break;
        case PLANT_FAULT_BUS_BABBLE: {
            const int n = (int)llround(sl->f.value);
            out->babble_frames = out->babble_frames > n ? out->babble_frames : n;
            break;
        }
        case PLANT_FAULT_BUS_LOSS:
            out->loss_fraction = fmax(out->loss_fraction, sl->f.value);
            break;
        case PLANT_FAULT_CLOCK_LATE: {
            const uint32_t lag = (uint32_t)llround(sl->f.value);
            out->clock_lag = out->clock_lag > lag ? out->clock_lag : lag;
            break;
        }
        case PLANT_FAULT_CLOCK_FROZEN: {
            const uint32_t lag = (uint32_t)(last >= sl->onset_ms ? last - sl->onset_ms : 0);
            out->clock_frozen = true;
            out->clock_lag = out->clock_lag > lag ? out->clock_lag : lag;
            break;
        }
        default:
            break;
        }
    }
}

bool plant_fault_bus_drop(plant_t *pl, double fraction)
{
    return fraction > 0.0 && plant_rng_uniform(pl->fault_rng) < fraction;
}

static bool lane(int index, int i)
{
    return index < 0 || index == i;
}

static double clip(double v, double range, bool *sat)
{
    if (v >= range) {
        *sat = true;
        return range;
    }
    if (v <= -range) {
        *sat = true;
        return -range;
    }
    return v;
}

void plant_fault_sensors(plant_t *pl, plant_sensors_t *y, int64_t true_count, const double nz[6])
{
    const int64_t delta = pl->enc_have_prev ? true_count - pl->enc_prev_count : 0;
    pl->enc_prev_count = true_count;
    pl->enc_have_prev = true;
    if (pl->fault_active != 0) {
        const plant_params_t *p = &pl->p;
        const double res = p->tc_resolution_degc;
        const double t_now = (double)period_index(pl) * 1e-3;
        double *probe[2] = {&y->probe_x_m, &y->probe_y_m};
        double *accel[2] = {&y->accel_x_m_s2, &y->accel_y_m_s2};
        double *tc[2] = {&y->tc_a_degc, &y->tc_b_degc};
        bool probe_touched = false, accel_touched = false;
        bool psat = false, asat = false;
        for (int s = 0; s < PLANT_MAX_FAULTS; s++) {
            plant_fault_slot_t *sl = &pl->fault[s];
            if (!sl->used || !sl->active) {
                continue;
            }
            const plant_fault_t *f = &sl->f;
            switch (f->kind) {
            case PLANT_FAULT_ENCODER_STUCK:
                pl->enc_offset -= delta;
                break;
            case PLANT_FAULT_ENCODER_LOST: {
                sl->enc_lost_acc += f->value * (double)delta;
                const double whole = trunc(sl->enc_lost_acc);
                pl->enc_offset -= (int64_t)whole;
                sl->enc_lost_acc -= whole;
                break;
            }
            case PLANT_FAULT_ENCODER_SIGN:
                pl->enc_offset -= 2 * delta;
                break;
            case PLANT_FAULT_PROBE_STUCK:
            case PLANT_FAULT_PROBE_OFFSET:
            case PLANT_FAULT_PROBE_SATURATE:
            case PLANT_FAULT_PROBE_NOISE:
                probe_touched = true;
                for (int i = 0; i < 2; i++) {
                    if (!lane(f->index, i)) {
                        continue;
                    }
                    if (f->kind == PLANT_FAULT_PROBE_STUCK) {
                        *probe[i] = sl->hold[i];
                    } else if (f->kind == PLANT_FAULT_PROBE_OFFSET) {
                        *probe[i] += f->value;
                    } else if (f->kind == PLANT_FAULT_PROBE_SATURATE) {
                        *probe[i] = f->value > 0.0 ? p->probe_range_m : -p->probe_range_m;
                    } else {
                        *probe[i] +=
                            f->value * plant_rng_gauss(pl->fault_rng, &pl->fault_gauss_have,
                                                       &pl->fault_gauss_next);
                    }
                }
                break;
            case PLANT_FAULT_ACCEL_STUCK:
            case PLANT_FAULT_ACCEL_OFFSET:
                accel_touched = true;
                for (int i = 0; i < 2; i++) {
                    if (lane(f->index, i)) {
                        *accel[i] =
                            f->kind == PLANT_FAULT_ACCEL_STUCK ? sl->hold[i] : *accel[i] + f->value;
                    }
                }
                break;
            case PLANT_FAULT_TC_DETACHED: {
                const int c = f->index;
                const double target =
                    f->value * pl->ambient_degc + (1.0 - f->value) * pl->x[PLANT_X_AIR + c];
                sl->lag_degc += (target - sl->lag_degc) * -expm1(-1e-3 / f->value2);
                *tc[c] = res * round((sl->lag_degc + p->tc_noise_degc * nz[4 + c]) / res);
                break;
            }
            case PLANT_FAULT_TC_STUCK:
                *tc[f->index] = sl->hold[f->index];
                break;
            case PLANT_FAULT_TC_OFFSET: {
                const double off = f->value + f->value2 * (t_now - (double)sl->onset_ms * 1e-3);
                *tc[f->index] = res * round((*tc[f->index] + off) / res);
                break;
            }
            case PLANT_FAULT_TC_OPEN:
                *tc[f->index] = NAN;
                break;
            case PLANT_FAULT_CURRENT_STUCK:
                y->motor_current_A = sl->hold[0];
                break;
            case PLANT_FAULT_CURRENT_OFFSET:
                y->motor_current_A += f->value;
                break;
            default:
                break;
            }
        }
        /* ranges and saturation flags after the faults; a stuck reading keeps its flag */
        if (probe_touched) {
            for (int i = 0; i < 2; i++) {
                *probe[i] = clip(*probe[i], p->probe_range_m, &psat);
            }
            y->probe_saturated = y->probe_saturated || psat;
        }
        if (accel_touched) {
            for (int i = 0; i < 2; i++) {
                *accel[i] = clip(*accel[i], p->accel_range_m_s2, &asat);
            }
            y->accel_saturated = y->accel_saturated || asat;
        }
    }
    const int64_t c = true_count + pl->enc_offset;
    y->encoder_count = (uint32_t)((uint64_t)c & 0xFFFFFFFFull);
    pl->last_y = *y;
}
