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
 * inside fault_mask latch into `faults` (sticky) and force FAULT in the same step (the
 * CTRL_F_RAMP_STOP causes alone: STOP first while the shaft turns, then FAULT); causes
 * outside the mask latch into `warnings` (sticky, no state change). Only a CLEAR request
 * resets them, and in FAULT only when no masked cause is present any more (otherwise the
 * request is refused and `clear_refused` grows). All counters only grow. CTRL_F_ESTOP is
 * always inside the mask: no fault_mask turns the e-stop into a warning.
 * Requests that make no sense in the current state are ignored and counted.
 */
#ifndef SUPERVISOR_H
#define SUPERVISOR_H

#include <stdbool.h>
#include <stdint.h>

/* States (CTRL_STATE_*), requests (CTRL_REQ_*, the values of HOST_CMD.Request) and fault
 * bits (CTRL_F_BIT_<NAME> bit numbers, CTRL_F_<NAME> masks, CTRL_F_ALL) are generated from the
 * DBC's value tables CTRL_STATE, CTRL_REQ and CTRL_F_BIT (firmware/rig.dbc, rig_host.dbcgen). */
#include "rig_enums.h"

/** Causes whose reaction is a controlled ramp to stop (not a free-wheel): latched in RUN, HOLD
 * or STOP they take the supervisor to STOP, and to FAULT once the shaft is at rest. */
#define CTRL_F_RAMP_STOP CTRL_F_HOST_LOST

/** Width of the fault word (CTRL_STATUS.Faults). */
#define CTRL_F_WORD_BITS 32u
_Static_assert(RIG_N_CTRL_F_BIT <= CTRL_F_WORD_BITS, "fault bits beyond the 32-bit word");

typedef struct {
    uint8_t state;          /**< CTRL_STATE_* */
    uint32_t faults;        /**< sticky masked causes */
    uint32_t warnings;      /**< sticky unmasked causes */
    uint32_t transitions;   /**< state changes (grows) */
    uint32_t fault_entries; /**< entries into FAULT (grows) */
    uint32_t req_ignored;   /**< requests that did not apply (grows) */
    uint32_t clear_refused; /**< CLEAR refused because a cause is present (grows) */
    /** steps in which each cause bit was newly latched (grows) */
    uint32_t cause_count[CTRL_F_WORD_BITS];
} supervisor_t;

typedef struct {
    uint32_t causes; /**< fault causes present now */
    bool ready;      /**< BOOT may end (all inputs fresh) */
    bool stopped;    /**< STOP may end (reference 0 and shaft at rest) */
    uint8_t request; /**< CTRL_REQ_* this step */
} supervisor_in_t;

void supervisor_init(supervisor_t *s);

/** One step; returns the new state. */
uint8_t supervisor_step(supervisor_t *s, const supervisor_in_t *in, uint32_t fault_mask);

#endif /* SUPERVISOR_H */
