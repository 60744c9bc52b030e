/*
 * Fuzz target: the schedule tables (firmware/core/tsched.h): transfer (entries, commit),
 * on/off/clear and the speed look-up, in any order and with any values.
 *
 * Input: records of 8 bytes [op, table, index, count, a_lo, a_hi, b_lo, b_hi]:
 *   op % 8: 0..2 entry (speed a [mHz], set-point b [0.01 degC], sent as the wire's floats;
 *           op bit 3: a NaN set-point), 3 commit (op bit 4: the checksum of the entries
 *           sent so far, so a well-formed transfer passes its CRC; else a = checksum),
 *           4 on (follow a&1, a&2), 5 off, 6 clear, 7 step (speed a [10 mHz], ramp phase b&1)
 * Invariants: every call returns 0 or tsched_errno(last_error); an installed table always
 * obeys every rule of the header (1..16 entries, entry 0 at 0 Hz, strictly rising speeds within
 * speed_max_hz, set-points within [sp_min_degc, sp_max_degc]); while on, the set-point is
 * finite and one of the active table's entries; the counters never go down.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rig_enums.h"
#include "tsched.h"
#include "fuzz_check.h"

static const tsched_cfg_t CFG = {
    .speed_max_hz = 50.0f, .hyst_hz = 0.05f, .sp_min_degc = 20.0f, .sp_max_degc = 85.0f};

static void check_tables(const tsched_t *s)
{
    for (unsigned t = 0; t < TSCHED_N_TABLES; t++) {
        const tsched_table_t *tab = &s->tab[t];
        CHECK(tab->n <= TSCHED_MAX_ENTRIES);
        if (tab->n == 0) {
            continue;
        }
        CHECK(tab->speed_mhz[0] == 0u);
        for (unsigned i = 0; i < tab->n; i++) {
            CHECK(tab->speed_mhz[i] <= (uint16_t)(CFG.speed_max_hz * 1000.0f));
            CHECK(tab->sp_cdegc[i] >= (uint16_t)(CFG.sp_min_degc * 100.0f));
            CHECK(tab->sp_cdegc[i] <= (uint16_t)(CFG.sp_max_degc * 100.0f));
            CHECK(i == 0 || tab->speed_mhz[i] > tab->speed_mhz[i - 1]);
        }
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static tsched_t s;
    tsched_init(&s);
    uint16_t sent_mhz[TSCHED_MAX_ENTRIES] = {0}, sent_cdeg[TSCHED_MAX_ENTRIES] = {0};
    uint32_t rejected = 0, entry_errors = 0, committed = 0;
    for (size_t off = 0; off + 8 <= size; off += 8) {
        const uint8_t *r = data + off;
        const uint8_t table = r[1] & 3u, index = r[2] & 31u, count = r[3] & 31u;
        const uint16_t a = (uint16_t)(r[4] | (r[5] << 8)), b = (uint16_t)(r[6] | (r[7] << 8));
        int rc = 0;
        switch (r[0] % 8u) {
        case 0:
        case 1:
        case 2: {
            const float sp = (r[0] & 8u) ? NAN : (float)b * 0.01f;
            rc = tsched_entry(&s, table, index, count, (float)a * 0.001f, sp);
            if (index < TSCHED_MAX_ENTRIES) {
                sent_mhz[index] = a;
                sent_cdeg[index] = b;
            }
            break;
        }
        case 3: {
            const uint16_t sum =
                (r[0] & 16u) ? tsched_checksum(table, count, sent_mhz, sent_cdeg) : a;
            rc = tsched_commit(&s, &CFG, table, count, count <= TSCHED_MAX_ENTRIES ? sum : a);
            break;
        }
        case 4:
            rc = tsched_on(&s, (a & 1u) != 0u, (a & 2u) != 0u);
            break;
        case 5:
            tsched_off(&s);
            break;
        case 6:
            tsched_clear(&s);
            break;
        default: {
            const bool on = tsched_step(&s, &CFG, (float)a * 0.01f, (b & 1u) != 0u);
            CHECK(on == s.on);
            if (on) {
                CHECK(isfinite(s.setpoint_degc));
                const tsched_table_t *t = &s.tab[s.active];
                CHECK(s.active < TSCHED_N_TABLES && t->n > 0 && s.index < t->n);
                CHECK(s.setpoint_degc == (float)t->sp_cdegc[s.index] * 0.01f);
            }
            break;
        }
        }
        CHECK(rc == 0 || rc == tsched_errno(s.last_error));
        check_tables(&s);
        CHECK(s.rejected >= rejected && s.entry_errors >= entry_errors && s.committed >= committed);
        rejected = s.rejected;
        entry_errors = s.entry_errors;
        committed = s.committed;
    }
    return 0;
}
