/*
 * Fuzz target: rig_sil's schedule-table reader (firmware/sil/sched_csv.h), what --schedule and
 * --steady-schedule parse.
 *
 * Input: the file's bytes. Invariants: 0 or -EINVAL / -ERANGE / -E2BIG with a message; on 0 the
 * table has 1..TSCHED_MAX_ENTRIES entries, each within the wire range.
 */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>

#include "sched_csv.h"
#include "fuzz_check.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    sched_table_t t;
    char err[200] = "";
    const int rc = sched_csv_parse((const char *)data, size, &t, err, sizeof err);
    CHECK(rc == 0 || rc == -EINVAL || rc == -ERANGE || rc == -E2BIG);
    if (rc != 0) {
        CHECK(err[0] != '\0');
        return 0;
    }
    CHECK(t.n >= 1 && t.n <= (int)TSCHED_MAX_ENTRIES);
    for (int i = 0; i < t.n; i++) {
        CHECK(t.mhz[i] <= (uint16_t)(SCHED_WIRE_SPEED_MAX_HZ * 1000.0));
        CHECK(t.cdeg[i] >= (uint16_t)(SCHED_WIRE_SP_MIN_DEGC * 100.0));
        CHECK(t.cdeg[i] <= (uint16_t)(SCHED_WIRE_SP_MAX_DEGC * 100.0));
    }
    return 0;
}
