/*
 * tsched - speed-scheduled chamber set-points: a speed -> temperature table sent by the host,
 * validated on receipt, and followed by the estimated shaft speed.
 *
 * Tables. Two of them, as the host planner (rig_host.schedule_planner) writes them:
 *   TSCHED_RAMP    optimised for a ramp-up (the chamber lag is planned in: each change of
 *                  level is commanded before the speed where it pays);
 *   TSCHED_STEADY  for constant speed (within a few % of the best level at every speed).
 * Each holds 1..TSCHED_MAX_ENTRIES entries (speed_hz, setpoint_degc), entry 0 at 0 Hz, speeds
 * strictly increasing; the set-point of entry i applies from its speed up to entry i+1's
 * (a step function, exactly the planner's Schedule.at()). Values are kept at the wire's
 * resolution (1 mHz, 0.01 degC) as integers: that is what the checksum covers.
 *
 * Transfer (tsched_entry, tsched_commit), double buffered: entries go into a staging buffer,
 * never into a table in use. Index 0 opens a transfer of `count` entries for one table (and
 * abandons any open one); the others must follow in order with the same table and count.
 * COMMIT validates the staged table against every rule below and only then copies it into
 * the installed slot in one go, so a partial or bad table is never active; a rejected commit
 * leaves the installed tables as they were. Rules, in the order checked (first failure wins;
 * its code is last_error):
 *   entry:  table id 0/1 (E_TABLE), count 1..16 (E_COUNT), index < count (E_INDEX),
 *           index 0 or the next one of the open transfer with the same table/count (E_SEQUENCE)
 *   commit: table id (E_TABLE); an open transfer of that table with that count (E_SEQUENCE /
 *           E_COUNT) and all its entries received (E_INCOMPLETE); every value finite
 *           (E_NONFINITE); speeds in [0, speed_max_hz] (E_SPEED); set-points in
 *           [sp_min_degc, sp_max_degc] (E_SETPOINT); entry 0 at 0 Hz (E_FIRST); speeds
 *           strictly increasing at the wire resolution (E_ORDER); CRC-16 checksum (E_CHECKSUM).
 * Every refused entry and every rejected commit is counted (entry_errors, rejected), sets
 * last_error and raises the status bit `rejected_flag` (cleared by the next accepted commit or
 * CLEAR). A refused entry also closes the transfer, so its commit is rejected too.
 *
 * Checksum: CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, not reflected, no final XOR; check
 * value 0x29B1 for "123456789") over the bytes table, count, then for each entry the raw
 * speed [mHz] and raw set-point [0.01 degC] as 16-bit little-endian values. A host computes it
 * over the values it puts on the wire (tsched_checksum on the raw values).
 *
 * Use (tsched_step, once per control step with the estimated speed): while scheduling is on,
 * the set-point is the entry whose speed interval holds |speed| in the table of the phase:
 * the ramp table while the ramp generator accelerates and at standstill (the next motion
 * from rest is a ramp-up, and the ramp plan starts in equilibrium at its first entry), the
 * steady table while holding a speed or decelerating (the steady table allows for both sweep
 * directions). With only one table installed it serves both phases. Stepping up to the next
 * entry happens exactly at its speed (as planned); stepping back down needs |speed| below the
 * entry's speed by hyst_hz, so estimator noise at a constant speed on a break cannot chatter
 * the set-point. A table switch or a new commit starts from a fresh look-up.
 * ON needs an installed table and at least one following chamber (else E_NO_TABLE /
 * E_FOLLOW, counted as rejected). Off: tsched_off (the controller calls it on a host set-point
 * frame and on FAULT), or CLEAR (also drops both tables). Turning off leaves the chambers at
 * their last set-point.
 *
 * No allocation, no clock, float32; counters only grow (saturating).
 */
#ifndef TSCHED_H
#define TSCHED_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define TSCHED_MAX_ENTRIES 16u
#define TSCHED_N_TABLES    2u

/* Generated from the DBC's value tables (firmware/rig.dbc): the tables TSCHED_RAMP,
 * TSCHED_STEADY (TSCHED); the HOST_SCHED_COMMIT.Op values TSCHED_OP_COMMIT, _ON, _OFF, _CLEAR
 * (TSCHED_OP); the rejection reasons TSCHED_E_* (TSCHED_E: last_error,
 * CTRL_TELEM_SCHED.LastError; functions return -code):
 *   TABLE      table id not 0 (ramp) or 1 (steady)
 *   COUNT      count not 1..16, or not the open transfer's count
 *   INDEX      index >= count
 *   SEQUENCE   entry out of order, or no open transfer for that table
 *   INCOMPLETE commit before all entries arrived
 *   NONFINITE  NaN or Inf value
 *   SPEED      speed outside [0, speed_max_hz]
 *   SETPOINT   set-point outside [sp_min_degc, sp_max_degc]
 *   FIRST      entry 0 is not at 0 Hz
 *   ORDER      speeds not strictly increasing
 *   CHECKSUM   CRC-16 mismatch
 *   NO_TABLE   ON without an installed table
 *   FOLLOW     ON without a chamber to follow
 *   DECODE     a schedule frame outside its DBC range (from the node)
 *   OP         unknown op */
#include "rig_enums.h"
#include "rig_errno.h"

/** Success (TSCHED_E_NONE in last_error). */
enum { TSCHED_OK = TSCHED_E_NONE };
_Static_assert(RIG_N_TSCHED == TSCHED_N_TABLES, "DBC value table TSCHED: one name per table");

typedef struct {
    float speed_max_hz; /**< [Hz] highest entry speed accepted */
    float hyst_hz;      /**< [Hz] step back down only this far below an entry's speed */
    float sp_min_degc;  /**< [degC] lowest set-point accepted (the chamber's limit) */
    float sp_max_degc;  /**< [degC] highest set-point accepted */
} tsched_cfg_t;

typedef struct {
    uint8_t n;                              /**< entries, 0 = no table */
    uint16_t speed_mhz[TSCHED_MAX_ENTRIES]; /**< [mHz] start speed of each entry */
    uint16_t sp_cdegc[TSCHED_MAX_ENTRIES];  /**< [0.01 degC] set-point of each entry */
} tsched_table_t;

typedef struct {
    tsched_table_t tab[TSCHED_N_TABLES];   /**< installed (validated) tables */
    float st_speed_hz[TSCHED_MAX_ENTRIES]; /**< staging buffer of the open transfer */
    float st_sp_degc[TSCHED_MAX_ENTRIES];
    uint8_t st_table, st_count, st_next;
    bool st_open;

    bool on;                /**< set-points follow the schedule */
    bool follow[2];         /**< chambers A, B follow */
    uint8_t active;         /**< table in use (TSCHED_RAMP/STEADY) */
    uint8_t index;          /**< entry in use */
    bool have_index;        /**< index is valid for the active table */
    float setpoint_degc;    /**< [degC] scheduled set-point now */
    bool rejected_flag;     /**< status bit: the last transfer/ON was rejected */
    uint8_t last_error;     /**< TSCHED_E_* of the last rejection */
    uint32_t rejected;      /**< commits and ONs rejected (grows) */
    uint32_t entry_errors;  /**< entry frames refused (grows) */
    uint32_t committed;     /**< tables installed (grows) */
    uint32_t abandoned;     /**< transfers replaced by a new index 0 before their commit */
    uint32_t table_changes; /**< switches between ramp and steady table in use (grows) */
} tsched_t;

void tsched_init(tsched_t *s);

/** Check a configuration: 0, or -RIG_EINVAL (non-finite, speed_max <= 0, hyst < 0,
 * sp_min >= sp_max). */
int tsched_cfg_check(const tsched_cfg_t *cfg);

/** The errno value (rig_errno.h) a function returns for rejection reason TSCHED_E_*; the reason
 * itself is in last_error (and on the wire). */
int tsched_errno(uint8_t reason);

/** One received entry. @return 0, or tsched_errno(reason) (refused, counted, transfer closed). */
int tsched_entry(tsched_t *s, uint8_t table, uint8_t index, uint8_t count, float speed_hz,
                 float setpoint_degc);

/** A schedule frame that could not be decoded (reason TSCHED_E_DECODE): counted as an entry
 * error, the open transfer is closed. */
void tsched_bad_frame(tsched_t *s);

/** Validate the open transfer of `table` and install it. @return 0 or tsched_errno(reason). */
int tsched_commit(tsched_t *s, const tsched_cfg_t *cfg, uint8_t table, uint8_t count,
                  uint16_t checksum);

/** Scheduling on for the chambers with follow_a / follow_b. @return 0 or tsched_errno(reason). */
int tsched_on(tsched_t *s, bool follow_a, bool follow_b);

/** Scheduling off (tables kept). */
void tsched_off(tsched_t *s);

/** Drop both tables and any open transfer, scheduling off, status bit cleared. */
void tsched_clear(tsched_t *s);

/**
 * One control step: |speed_hz| and the phase (ramp_phase: accelerating or at standstill).
 * @return true when scheduling is on; then s->setpoint_degc is the set-point to apply.
 */
bool tsched_step(tsched_t *s, const tsched_cfg_t *cfg, float speed_hz, bool ramp_phase);

/** CRC-16/CCITT-FALSE of len bytes. */
uint16_t tsched_crc16(const uint8_t *data, size_t len);

/** The table checksum over raw wire values (speed [mHz], set-point [0.01 degC]). */
uint16_t tsched_checksum(uint8_t table, uint8_t count, const uint16_t *speed_mhz,
                         const uint16_t *sp_cdegc);

#endif /* TSCHED_H */
