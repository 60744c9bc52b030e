/*
 * hil_node - the HIL plant as a CAN node: protocol logic of build/hil_plant.
 *
 * This module turns the plant's sensors into the DBC frames of firmware/rig.dbc and the
 * controller's frames into held actuator commands. It includes no OS header and reads no
 * clock: the caller passes now_us (a free-running microsecond clock) and owns all state.
 * The Linux socket code is the POSIX real-time kit's adapter (posix_rt/can_linux.c), the
 * loops in main.c.
 *
 * Frames the node accepts (everything else is kept out by the kernel filter):
 *   CTRL_MOTOR  0x100  motor voltage + drive enable for a tick (1 kHz)
 *   CTRL_HEATER 0x108  heater duties for a tick (100 Hz)
 *   CTRL_STATUS 0x020  controller heartbeat (10 Hz)
 * Each must pass the E2E checks of firmware/protocol/rig_e2e.h (DLC 8, CRC-8, alive counter)
 * and then the node's own checks, in this order; a frame failing one is rejected, counted
 * under that reason, and never changes the held command:
 *   range   motor voltage outside +/-HIL_NODE_V_MAX_V, a non-finite value, DriveEnable > 1,
 *           heater duty outside 0..100 % (the wire allows up to 655.35 %)
 *   past    Tick older than the current tick (lockstep); in real time older than the last
 *           accepted command of that kind (a replay or a reordered frame) or more than
 *           HIL_NODE_REALTIME_AGE ticks old
 *   future  Tick ahead of the current tick (no sensor frame for it was sent yet)
 *
 * Ticks: the node's tick counter n is 32 bit; the wire carries n mod 2^16, and ages are
 * computed as the signed 16-bit difference, so a command is attributed correctly while it is
 * less than 32768 ticks old.
 *
 * Controller loss: at the end of every tick the node checks whether a CTRL_MOTOR for that
 * tick (lockstep) or any fresh CTRL_MOTOR since the last tick (real time) was accepted. If not,
 * the tick is a miss: the last command is held and `misses` grows. After cfg.lost_after_misses
 * consecutive misses, or at a miss cfg.lost_after_us or more after the last accepted
 * CTRL_MOTOR (a bound in time that does not depend on how long each tick took), the
 * controller is declared lost: the node applies its safe state (motor
 * voltage 0, both heaters off), counts `lost_events` and stays safe until an accepted
 * CTRL_MOTOR arrives. Misses are only counted after the first accepted CTRL_MOTOR; until
 * then the node applies the safe state.
 */
#ifndef HIL_NODE_NODE_H
#define HIL_NODE_NODE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "hil_plant/plant.h"
#include "rig_bounds.h" /* RIG_CTRL_MOTOR_MOTOR_VOLTAGE_MAX: the DBC range, generated */
#include "rig_e2e.h"

#ifdef __cplusplus
extern "C" {
#endif

#define HIL_NODE_V_MAX_V         ((double)RIG_CTRL_MOTOR_MOTOR_VOLTAGE_MAX) /* [V] |V| accepted */
#define HIL_NODE_MAX_TX_FRAMES   4       /* most frames the node sends in one tick */
#define HIL_NODE_REALTIME_AGE    200     /* [ticks] oldest command accepted in real time */
#define HIL_NODE_MOTOR_STALE_us  100000u /* [us] E2E resync timeout of CTRL_MOTOR */
#define HIL_NODE_HEATER_STALE_us 200000u
#define HIL_NODE_STATUS_STALE_us 500000u

/* Why on_frame rejected a frame (a negative errno value, rig_errno.h) or 0 when accepted. */
enum {
    HIL_NODE_OK = 0,
    HIL_NODE_REJ_DLC = -RIG_EMSGSIZE,
    HIL_NODE_REJ_UNKNOWN = -RIG_ENOENT,
    HIL_NODE_REJ_CRC = -RIG_EBADMSG,
    HIL_NODE_REJ_REPEAT = -RIG_EALREADY,
    HIL_NODE_REJ_RANGE = -RIG_ERANGE,
    HIL_NODE_REJ_PAST = -RIG_ESTALE,
    HIL_NODE_REJ_FUTURE = -RIG_EAGAIN,
    HIL_NODE_EINVAL = -RIG_EINVAL
};

typedef enum { HIL_NODE_LOCKSTEP = 0, HIL_NODE_REALTIME = 1 } hil_node_mode_t;

typedef struct {
    hil_node_mode_t mode;
    uint32_t lost_after_misses; /* consecutive missed ticks -> controller lost (>= 1) [-] */
    uint32_t lost_after_us;     /* also lost when a miss comes this long after the last
                                   accepted CTRL_MOTOR; 0 = off [us] */
} hil_node_cfg_t;

/* Counters: they only grow. */
typedef struct {
    uint64_t rx_frames;      /* frames handed to on_frame */
    uint64_t accepted_motor; /* accepted CTRL_MOTOR */
    uint64_t accepted_heater;
    uint64_t accepted_status;
    uint64_t rej_dlc;
    uint64_t rej_crc;
    uint64_t rej_repeat;  /* alive counter repeated */
    uint64_t rej_unknown; /* ID the node does not take (only if the kernel filter lets it by) */
    uint64_t rej_range;   /* out-of-range or non-finite values */
    uint64_t rej_past;    /* commands for ticks from the past / replays */
    uint64_t rej_future;  /* commands for ticks not sent yet */
    uint64_t seq_skipped; /* accepted frames after skipped alive counters (E2E) */
    uint64_t misses;      /* ticks without a fresh motor command (held last command) */
    uint64_t lost_events; /* times the controller was declared lost */
    uint64_t safe_ticks;  /* ticks spent in the safe state */
} hil_node_counters_t;

/* One frame to send. */
typedef struct {
    uint32_t can_id;
    uint8_t data[8];
} hil_node_frame_t;

typedef struct {
    hil_node_cfg_t cfg;
    uint32_t tick;             /* current tick n (sensor frames of n sent, command awaited) */
    plant_actuators_t cmd;     /* last accepted command (voltage already 0 if drive disabled) */
    bool drive_enable;         /* DriveEnable of the last accepted CTRL_MOTOR */
    bool heater_power[2];      /* PowerEnableA/B of the last accepted CTRL_HEATER (false before
                                * the first and in the safe state): plant_set_heater_power */
    bool motor_this_tick;      /* an acceptable CTRL_MOTOR arrived for this tick */
    bool heard_controller;     /* a CTRL_MOTOR was ever accepted */
    bool lost;                 /* controller declared lost: safe state applied */
    uint32_t consecutive_miss; /* misses in a row */
    int32_t last_motor_tick;   /* wire tick of the last accepted CTRL_MOTOR (-1 none) */
    uint32_t last_motor_us;    /* now_us when it was accepted */
    int32_t last_heater_tick;
    uint8_t ctrl_state;   /* State of the last accepted CTRL_STATUS */
    uint32_t ctrl_faults; /* Faults of the last accepted CTRL_STATUS */
    uint8_t tx_alive[4];  /* alive counters: THERMO, STATUS, ACCEL, ENC_PROBE */
    uint32_t clock_lag;   /* the frames carry tick - clock_lag: a late or frozen plant clock
                             (fault injection, plant_fault_bus); 0 normally [ticks] */
    hil_node_counters_t cnt;
    rig_e2e_rx_t rx; /* E2E receiver (firmware/protocol/rig_e2e) */
} hil_node_t;

/* Initialise. cfg->lost_after_misses must be >= 1. @retval 0 or HIL_NODE_EINVAL. */
int hil_node_init(hil_node_t *node, const hil_node_cfg_t *cfg);

/*
 * One received frame. @retval HIL_NODE_OK accepted, or a negative HIL_NODE_REJ_* reason
 * (counted). Never fails on any content: every byte pattern and length is handled.
 */
int hil_node_on_frame(hil_node_t *node, uint32_t can_id, const uint8_t *data, size_t dlc,
                      uint32_t now_us);

/*
 * Close the current tick: decide miss / lost, then advance to the next tick. Writes the
 * actuators to apply for the coming 1 ms step (held command or safe state) into *u.
 * @return true when this tick was a miss.
 */
bool hil_node_end_tick(hil_node_t *node, uint32_t now_us, plant_actuators_t *u);

/*
 * The frames for the current tick from the sensors *y, in bus order (PLANT_THERMO on
 * n % 10 == 0, PLANT_STATUS on n % 10 == 5, PLANT_ACCEL, PLANT_ENC_PROBE last: it closes the
 * tick). Values are clamped to the DBC ranges; a non-finite thermocouple is sent as a fault.
 * @return number of frames written (<= HIL_NODE_MAX_TX_FRAMES, and <= cap).
 */
size_t hil_node_tx_frames(hil_node_t *node, const plant_sensors_t *y, bool contact,
                          hil_node_frame_t *out, size_t cap);

/* Sum of all rejection counters. */
uint64_t hil_node_rejected(const hil_node_counters_t *cnt);

/* Wire form of a tick. */
static inline uint16_t hil_node_wire_tick(uint32_t tick)
{
    return (uint16_t)(tick & 0xFFFFu);
}

#ifdef __cplusplus
}
#endif
#endif /* HIL_NODE_NODE_H */
