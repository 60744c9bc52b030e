/*
 * hil_plant fault injection: sensor, actuator, motor/drive, mechanical and bus faults of the
 * rig, injected into a running plant (plant.h) to prove the controller's detections (the FMEA
 * matrix, firmware/SAFETY.md). hil_plant/README.md "Fault injection" lists every kind with its
 * parameters and what it does to the model.
 *
 * Contract
 *  - A fault is a plant_fault_t: its kind, a target index, up to two parameters and its time
 *    pattern. Up to PLANT_MAX_FAULTS faults are held in the plant_t itself (no allocation).
 *  - Time pattern, in simulated time t: the fault is active for start_s <= t < start_s +
 *    duration_s (duration_s = 0: permanent, until cleared); with period_s > 0 it is
 *    intermittent: within that window, active while (t - start_s) mod period_s < duty *
 *    period_s. The pattern is evaluated once per 1 ms period, at its start (the step that
 *    begins at t = start_s is the first one affected).
 *  - Every fault that becomes active or inactive is recorded: plant_truth_t.fault_active has
 *    bit (1 << kind) for every kind active in the last step, and plant_fault_events() returns
 *    the onsets and ends with their simulated times, for logs.
 *  - Determinism: random faults (encoder lost counts, probe noise bursts, bus frame loss) draw
 *    from a stream of their own, seeded from the plant seed; a plant without faults gives the
 *    same bits as before fault injection existed, and the same seed and faults give the same
 *    bits.
 *  - Bus faults (PLANT_FAULT_BUS_*) do not change the physics: the node that carries the plant
 *    onto a bus (rig_sil in memory, the HIL plant node on SocketCAN) asks plant_fault_bus()
 *    what to do with its frames.
 *  - Errors: 0 or a negative PLANT_E* code; messages into err (err_size bytes, may be NULL).
 */
#ifndef HIL_PLANT_FAULT_H
#define HIL_PLANT_FAULT_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Fault kinds. The value is the bit number in plant_truth_t.fault_active; never renumber. */
typedef enum {
    PLANT_FAULT_NONE = 0,
    /* encoder */
    PLANT_FAULT_ENCODER_STUCK = 1, /* count frozen (counts lost while stuck stay lost) */
    PLANT_FAULT_ENCODER_LOST = 2,  /* value = fraction of edges missed [-] (0, 1] */
    PLANT_FAULT_ENCODER_SIGN = 3,  /* count runs backwards (A/B swapped) */
    PLANT_FAULT_ENCODER_JUMP = 4,  /* value = counts added at each onset [counts] */
    /* proximity probes (index: 0 x, 1 y, -1 both) */
    PLANT_FAULT_PROBE_STUCK = 5,    /* reading frozen at its last value */
    PLANT_FAULT_PROBE_OFFSET = 6,   /* value = offset added [m] */
    PLANT_FAULT_PROBE_SATURATE = 7, /* reads the range end of the sign of value, flag set */
    PLANT_FAULT_PROBE_NOISE = 8,    /* value = extra white noise sigma [m] */
    /* housing accelerometers (index: 0 x, 1 y, -1 both) */
    PLANT_FAULT_ACCEL_STUCK = 9,   /* reading frozen at its last value */
    PLANT_FAULT_ACCEL_OFFSET = 10, /* value = offset added [m/s^2] */
    /* thermocouples (index: 0 chamber A, 1 chamber B) */
    PLANT_FAULT_TC_DETACHED = 11, /* reads a lag (value2 [s]) of value * ambient +
                                     (1 - value) * air; value = ambient weight [-] [0, 1] */
    PLANT_FAULT_TC_STUCK = 12,    /* reading frozen at its last value */
    PLANT_FAULT_TC_OFFSET = 13,   /* value = offset [degC] + value2 = drift [degC/s] * time
                                     since the onset */
    PLANT_FAULT_TC_OPEN = 14,     /* open circuit: reads NaN (sent as the TcFault flag) */
    /* heaters (index: 0 chamber A, 1 chamber B, -1 both) */
    PLANT_FAULT_HEATER_OPEN = 15,   /* failed open: no power whatever the duty */
    PLANT_FAULT_HEATER_WELDED = 16, /* relay welded: full power whatever the duty */
    /* motor and drive */
    PLANT_FAULT_MOTOR_OPEN = 17,    /* armature open circuit: no current, no torque */
    PLANT_FAULT_MOTOR_SHORT = 18,   /* value = fraction of turns shorted [-] (0, 0.9]: R, kt
                                       and ke scale by 1 - value */
    PLANT_FAULT_MOTOR_LOAD = 19,    /* value = extra load torque [N m] against the motion
                                       (Coulomb-like; above the drive's torque: jammed) */
    PLANT_FAULT_COUPLING_SLIP = 20, /* value = torque the slipping coupling still carries
                                       [N m]; the rest of the motor torque is lost in slip */
    /* mechanics */
    PLANT_FAULT_IMBALANCE = 21,     /* value = imbalance added [kg m^2] at phase value2 [rad]
                                       (mass loss) */
    PLANT_FAULT_SPRING_BROKEN = 22, /* index = spring PLANT_SPRING_* (0..3): no force */
    PLANT_FAULT_RUB = 23,           /* value = contact clearance reduced to [m] */
    /* bus (applied by the node that carries the plant's frames) */
    PLANT_FAULT_BUS_SILENT = 24,   /* the plant sends nothing */
    PLANT_FAULT_BUS_BABBLE = 25,   /* value = extra invalid frames per tick [-] (>= 1) */
    PLANT_FAULT_BUS_LOSS = 26,     /* value = fraction of the plant's frames lost [-] (0, 1] */
    PLANT_FAULT_CLOCK_LATE = 27,   /* the plant clock (frame Tick) lags value [ticks] behind */
    PLANT_FAULT_CLOCK_FROZEN = 28, /* the plant clock (frame Tick) stays at its onset value */
    /* motor-current sensor */
    PLANT_FAULT_CURRENT_STUCK = 29,  /* reading frozen at its last value */
    PLANT_FAULT_CURRENT_OFFSET = 30, /* value = offset added [A] */
    PLANT_FAULT_N_KINDS = 31
} plant_fault_kind_t;

#define PLANT_MAX_FAULTS        16 /* faults one plant holds at once */
#define PLANT_FAULT_EVENT_QUEUE 32 /* onset/end records kept until read */
#define PLANT_FAULT_SPEC_SIZE   192

/* One fault: kind, target, parameters, time pattern (see the contract above). */
typedef struct {
    int kind;          /* plant_fault_kind_t */
    int index;         /* target (chamber, axis, spring) as the kind says; -1 = all [-] */
    double value;      /* first parameter, unit as the kind says */
    double value2;     /* second parameter (TC_DETACHED lag, TC_OFFSET drift, IMBALANCE
                          phase), else 0 */
    double start_s;    /* simulated time of the onset [s] */
    double duration_s; /* length of the window; 0 = permanent [s] */
    double period_s;   /* intermittent period; 0 = continuous [s] */
    double duty;       /* active fraction of each period (0, 1]; ignored when continuous [-] */
} plant_fault_t;

/* One onset or end, for logs. */
typedef struct {
    int slot;     /* id returned by plant_fault_inject */
    int kind;     /* plant_fault_kind_t */
    int index;    /* target */
    bool onset;   /* true: became active; false: became inactive (or was cleared) */
    double t_s;   /* simulated time of the change [s] */
    uint64_t seq; /* 0, 1, 2, ... per plant */
} plant_fault_event_t;

/* What the bus node does with the plant's frames in the coming period. */
typedef struct {
    bool silent;          /* send no frame */
    int babble_frames;    /* extra invalid frames to send [-] */
    double loss_fraction; /* drop each frame with this probability [-] */
    bool clock_frozen;    /* frames carry frozen_tick instead of the tick */
    uint32_t frozen_tick; /* [ticks] */
    uint32_t clock_lag;   /* frames carry tick - clock_lag [ticks] */
} plant_bus_fault_t;

/* Name of a kind ("encoder_stuck", ...; the spec and scenario name), NULL if out of range. */
const char *plant_fault_kind_name(int kind);

/* Kind of a name, or PLANT_ENOENT. */
int plant_fault_kind_from_name(const char *name);

/*
 * Parse a fault spec: "KIND[,key=value...]" with the keys
 *   index (or chamber=a|b, axis=x|y, spring=neg_x|pos_x|neg_y|pos_y), value, value2 (or the
 *   kind's parameter names of hil_plant/README.md: fraction, counts, offset_m, sign, sigma_m,
 *   offset_m_s2, ambient_weight, tau_s, offset_degc, drift_degc_s, turns, torque_N_m,
 *   imbalance_kg_m2, phase_rad, clearance_m, frames, lag_ticks, offset_A),
 *   start_s, duration_s, period_s, duty.
 * e.g. "encoder_stuck,start_s=3" or "tc_detached,chamber=a,ambient_weight=0.7,tau_s=20,
 * start_s=100". Unset parameters take the kind's defaults. The result is checked with
 * plant_fault_check. Returns 0, PLANT_ENOENT (unknown kind or key) or PLANT_EINVAL.
 */
int plant_fault_parse(const char *spec, plant_fault_t *f, char *err, size_t err_size);

/* The kind's defaults (parameters and index), start 0, permanent. Returns 0 or PLANT_ENOENT. */
int plant_fault_default(int kind, plant_fault_t *f);

/* Check ranges (kind known, index valid for the kind, parameters finite and within the
 * kind's range, start >= 0, duration >= 0, period >= 0, duty in (0, 1]).
 * Returns 0 or PLANT_EINVAL. */
int plant_fault_check(const plant_fault_t *f, char *err, size_t err_size);

/* Canonical spec text of *f (plant_fault_parse reads it back to the same fault). Returns the
 * length written (< size) or PLANT_EINVAL if it does not fit. */
int plant_fault_format(const plant_fault_t *f, char *buf, size_t size);

#ifdef __cplusplus
}
#endif

#endif /* HIL_PLANT_FAULT_H */
