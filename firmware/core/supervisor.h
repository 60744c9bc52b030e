/*
 * supervisor - the controller's state machine and its sticky faults.
 *
 *   BOOT --ready--> IDLE --RUN--> RUN <--HOLD/RUN--> HOLD
 *                    ^              \                 /
 *                    |               +--STOP--> STOP <+
 *                    +---- stopped ----------------/
 *   any state --fault--> FAULT --CLEAR (all causes gone)--> IDLE
 *
 * Faults: every step the caller passes the fault causes present now (CTRL_F_* bits). Causes
 * inside fault_mask latch into `faults` (sticky) and force FAULT in the same step; causes
 * outside the mask latch into `warnings` (sticky, no state change). Only a CLEAR request
 * resets them, and in FAULT only when no masked cause is present any more (otherwise the
 * request is refused and `clear_refused` grows). All counters only grow.
 * Requests that make no sense in the current state are ignored and counted.
 */
#ifndef SUPERVISOR_H
#define SUPERVISOR_H

#include <stdbool.h>
#include <stdint.h>

enum {
    CTRL_STATE_BOOT = 0,
    CTRL_STATE_IDLE = 1,
    CTRL_STATE_RUN = 2,
    CTRL_STATE_HOLD = 3,
    CTRL_STATE_STOP = 4,
    CTRL_STATE_FAULT = 5,
};

/* Requests (same values as HOST_CMD.Request in rig.dbc). */
enum {
    CTRL_REQ_NONE = 0,
    CTRL_REQ_RUN = 1,
    CTRL_REQ_HOLD = 2,
    CTRL_REQ_STOP = 3,
    CTRL_REQ_CLEAR = 4,
    CTRL_REQ_SET_SPEED = 5,
};

/* Fault bits (CTRL_STATUS.Faults). */
#define CTRL_F_ESTOP         (1u << 0)
#define CTRL_F_PLANT_HB_LOST (1u << 1)
#define CTRL_F_SENSOR_STALE  (1u << 2)
#define CTRL_F_OVERSPEED     (1u << 3)
#define CTRL_F_OVERTEMP_A    (1u << 4)
#define CTRL_F_OVERTEMP_B    (1u << 5)
#define CTRL_F_TC_A          (1u << 6)
#define CTRL_F_TC_B          (1u << 7)
#define CTRL_F_VIBRATION     (1u << 8)
#define CTRL_F_CONTACT       (1u << 9)
#define CTRL_F_CAN_ERRORS    (1u << 10)
#define CTRL_F_INPUT_INVALID (1u << 11)
#define CTRL_F_ALL           0x0FFFu

typedef struct {
    uint8_t state;            /**< CTRL_STATE_* */
    uint16_t faults;          /**< sticky masked causes */
    uint16_t warnings;        /**< sticky unmasked causes */
    uint32_t transitions;     /**< state changes (grows) */
    uint32_t fault_entries;   /**< entries into FAULT (grows) */
    uint32_t req_ignored;     /**< requests that did not apply (grows) */
    uint32_t clear_refused;   /**< CLEAR refused because a cause is present (grows) */
    uint32_t cause_count[16]; /**< steps in which each cause bit was newly latched (grows) */
} supervisor_t;

typedef struct {
    uint16_t causes; /**< fault causes present now */
    bool ready;      /**< BOOT may end (all inputs fresh) */
    bool stopped;    /**< STOP may end (reference 0 and shaft at rest) */
    uint8_t request; /**< CTRL_REQ_* this step */
} supervisor_in_t;

void supervisor_init(supervisor_t *s);

/** One step; returns the new state. */
uint8_t supervisor_step(supervisor_t *s, const supervisor_in_t *in, uint16_t fault_mask);

#endif /* SUPERVISOR_H */
