/*
 * sched_csv: the chamber set-point schedule tables of rig_sil (--schedule, --steady-schedule)
 * from the host planner's CSV (rig_host.schedule_planner: schedule.csv, steady_schedule.csv).
 *
 * Format: a header line naming the columns speed_hz and setpoint_degc (any order, other columns
 * allowed and ignored, at most SCHED_CSV_MAX_COLS), then one row per entry with exactly as many
 * comma-separated cells, each of the two a finite number. Blank lines and a trailing CR are
 * ignored; a line starting with '#' is a comment. Each entry must lie in the wire range of
 * HOST_SCHED_ENTRY (firmware/rig.dbc: SpeedHz 0..50 Hz, SetpointDegc 20..100 degC) and is
 * quantised to its resolution (1 mHz, 0.01 degC); at most TSCHED_MAX_ENTRIES entries. Every
 * other rule (entry 0 at 0 Hz, rising speeds, set-point limits) is the firmware's to check.
 *
 * Errors: 0, or -EINVAL (format) / -ERANGE (value outside the wire range) / -E2BIG (too many
 * entries, columns or bytes) with a message "line N: why" in err.
 */
#ifndef SCHED_CSV_H
#define SCHED_CSV_H

#include <stddef.h>
#include <stdint.h>

#include "tsched.h"

#define SCHED_CSV_MAX_COLS  16
#define SCHED_CSV_MAX_LINE  256    /**< [bytes] longest line */
#define SCHED_CSV_MAX_BYTES 65536u /**< [bytes] largest file */

#define SCHED_WIRE_SPEED_MAX_HZ 50.0  /**< [Hz] HOST_SCHED_ENTRY.SpeedHz maximum */
#define SCHED_WIRE_SP_MIN_DEGC  20.0  /**< [degC] HOST_SCHED_ENTRY.SetpointDegc minimum */
#define SCHED_WIRE_SP_MAX_DEGC  100.0 /**< [degC] HOST_SCHED_ENTRY.SetpointDegc maximum */

typedef struct {
    int n;                             /**< entries, 0 = no table */
    uint16_t mhz[TSCHED_MAX_ENTRIES];  /**< [mHz] raw wire value */
    uint16_t cdeg[TSCHED_MAX_ENTRIES]; /**< [0.01 degC] raw wire value */
} sched_table_t;

/** Parse `len` bytes of CSV text (need not be NUL-terminated) into *t. */
int sched_csv_parse(const char *text, size_t len, sched_table_t *t, char *err, size_t err_size);

#endif /* SCHED_CSV_H */
