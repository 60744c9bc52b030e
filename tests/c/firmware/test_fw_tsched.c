/* Unit tests of firmware/core/tsched (speed-scheduled chamber set-points) and its use in
 * ctrl_step: CRC-16 check value, every entry and commit validation rule (counted, status bit,
 * installed table untouched), double buffering, ON/OFF/CLEAR, step look-up with hysteresis,
 * ramp/steady table switching, NaN speed, and in ctrl_step: the set-points following the
 * table by the estimated speed and the ramp phase, off on a host set-point and on FAULT. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "unity.h"

#include "ctrl.h"
#include "tsched.h"
#include "whirl.h"

static const tsched_cfg_t CFG = {
    .speed_max_hz = 50.0f, .hyst_hz = 0.05f, .sp_min_degc = 20.0f, .sp_max_degc = 85.0f};

/* the planner's 25 s ramp table and a shortened steady table (rig_host.schedule_planner) */
static const uint16_t RAMP_MHZ[3] = {0u, 4000u, 12300u};
static const uint16_t RAMP_CDEG[3] = {3000u, 7000u, 5000u};
static const uint16_t STEADY_MHZ[4] = {0u, 6530u, 10430u, 13270u};
static const uint16_t STEADY_CDEG[4] = {7000u, 3000u, 7000u, 5000u};

/* Send a table of raw values as entries, then COMMIT with its checksum (+ delta). */
static int send_raw(tsched_t *s, uint8_t table, uint8_t n, const uint16_t *mhz,
                    const uint16_t *cdeg, uint16_t csum_delta)
{
    for (uint8_t i = 0; i < n; ++i) {
        const int rc = tsched_entry(s, table, i, n, 0.001f * (float)mhz[i], 0.01f * (float)cdeg[i]);
        if (rc != 0) {
            return rc;
        }
    }
    return tsched_commit(s, &CFG, table, n,
                         (uint16_t)(tsched_checksum(table, n, mhz, cdeg) + csum_delta));
}

/* Send float entries; the checksum is computed from their quantised values. */
static int send_f(tsched_t *s, uint8_t table, uint8_t n, const float *hz, const float *degc)
{
    uint16_t mhz[TSCHED_MAX_ENTRIES], cdeg[TSCHED_MAX_ENTRIES];
    for (uint8_t i = 0; i < n; ++i) {
        mhz[i] = isfinite(hz[i]) && hz[i] >= 0.0f ? (uint16_t)lroundf(hz[i] * 1000.0f) : 0u;
        cdeg[i] = isfinite(degc[i]) && degc[i] >= 0.0f ? (uint16_t)lroundf(degc[i] * 100.0f) : 0u;
        const int rc = tsched_entry(s, table, i, n, hz[i], degc[i]);
        if (rc != 0) {
            return rc;
        }
    }
    return tsched_commit(s, &CFG, table, n, tsched_checksum(table, n, mhz, cdeg));
}

static void with_ramp(tsched_t *s)
{
    tsched_init(s);
    TEST_ASSERT_EQUAL_INT64(0, send_raw(s, TSCHED_RAMP, 3, RAMP_MHZ, RAMP_CDEG, 0));
}

static float sp_at(tsched_t *s, float hz, bool ramp_phase)
{
    TEST_ASSERT_TRUE(tsched_step(s, &CFG, hz, ramp_phase));
    return s->setpoint_degc;
}

static void test_crc16_check_value_and_layout(void)
{
    TEST_ASSERT_EQUAL_INT64(0x29B1, tsched_crc16((const uint8_t *)"123456789", 9));
    TEST_ASSERT_EQUAL_INT64(0xFFFF, tsched_crc16(NULL, 0));
    /* table 0, count 2, entries (0 mHz, 3000), (4000 mHz = 0x0FA0, 7000 = 0x1B58) LE */
    const uint8_t bytes[] = {0, 2, 0x00, 0x00, 0xB8, 0x0B, 0xA0, 0x0F, 0x58, 0x1B};
    const uint16_t mhz[2] = {0u, 4000u}, cdeg[2] = {3000u, 7000u};
    TEST_ASSERT_EQUAL_INT64(tsched_crc16(bytes, sizeof bytes), tsched_checksum(0, 2, mhz, cdeg));
    /* table id and count are covered */
    TEST_ASSERT_NOT_EQUAL(tsched_checksum(0, 2, mhz, cdeg), tsched_checksum(1, 2, mhz, cdeg));
}

static void test_good_table_installs(void)
{
    tsched_t s;
    with_ramp(&s);
    TEST_ASSERT_EQUAL_INT64(3, s.tab[TSCHED_RAMP].n);
    TEST_ASSERT_EQUAL_INT64(12300, s.tab[TSCHED_RAMP].speed_mhz[2]);
    TEST_ASSERT_EQUAL_INT64(7000, s.tab[TSCHED_RAMP].sp_cdegc[1]);
    TEST_ASSERT_EQUAL_INT64(0, s.tab[TSCHED_STEADY].n);
    TEST_ASSERT_EQUAL_INT64(1, s.committed);
    TEST_ASSERT_EQUAL_INT64(0, s.rejected);
    TEST_ASSERT_EQUAL_INT64(0, s.entry_errors);
    TEST_ASSERT_FALSE(s.rejected_flag);
    TEST_ASSERT_FALSE(s.on); /* installing does not turn it on */
    TEST_ASSERT_FALSE(tsched_step(&s, &CFG, 5.0f, true));
    /* a 16-entry table is the largest */
    float hz[16], degc[16];
    for (int i = 0; i < 16; ++i) {
        hz[i] = 0.5f * (float)i;
        degc[i] = 20.0f + 4.0f * (float)i;
    }
    TEST_ASSERT_EQUAL_INT64(0, send_f(&s, TSCHED_STEADY, 16, hz, degc));
    TEST_ASSERT_EQUAL_INT64(16, s.tab[TSCHED_STEADY].n);
    TEST_ASSERT_EQUAL_INT64(8000, s.tab[TSCHED_STEADY].sp_cdegc[15]);
}

static void expect_entry_error(tsched_t *s, int rc, int code, uint32_t errors)
{
    TEST_ASSERT_EQUAL_INT64(tsched_errno((uint8_t)code), rc);
    TEST_ASSERT_EQUAL_INT64(code, s->last_error);
    TEST_ASSERT_EQUAL_INT64(errors, s->entry_errors);
    TEST_ASSERT_TRUE(s->rejected_flag);
    TEST_ASSERT_FALSE(s->st_open);
}

static void test_entry_rules(void)
{
    tsched_t s;
    with_ramp(&s);
    expect_entry_error(&s, tsched_entry(&s, 2, 0, 3, 0.0f, 30.0f), TSCHED_E_TABLE, 1);
    expect_entry_error(&s, tsched_entry(&s, 0, 0, 0, 0.0f, 30.0f), TSCHED_E_COUNT, 2);
    expect_entry_error(&s, tsched_entry(&s, 0, 0, 17, 0.0f, 30.0f), TSCHED_E_COUNT, 3);
    expect_entry_error(&s, tsched_entry(&s, 0, 3, 3, 0.0f, 30.0f), TSCHED_E_INDEX, 4);
    /* index > 0 without an open transfer */
    expect_entry_error(&s, tsched_entry(&s, 0, 1, 3, 4.0f, 70.0f), TSCHED_E_SEQUENCE, 5);
    /* out of order (index 2 after 0) */
    TEST_ASSERT_EQUAL_INT64(0, tsched_entry(&s, 0, 0, 3, 0.0f, 30.0f));
    expect_entry_error(&s, tsched_entry(&s, 0, 2, 3, 4.0f, 70.0f), TSCHED_E_SEQUENCE, 6);
    /* the refused entry closed the transfer: index 1 now is out of sequence too */
    expect_entry_error(&s, tsched_entry(&s, 0, 1, 3, 4.0f, 70.0f), TSCHED_E_SEQUENCE, 7);
    /* another table or count in the middle of a transfer */
    TEST_ASSERT_EQUAL_INT64(0, tsched_entry(&s, 0, 0, 3, 0.0f, 30.0f));
    expect_entry_error(&s, tsched_entry(&s, 1, 1, 3, 4.0f, 70.0f), TSCHED_E_SEQUENCE, 8);
    TEST_ASSERT_EQUAL_INT64(0, tsched_entry(&s, 0, 0, 3, 0.0f, 30.0f));
    expect_entry_error(&s, tsched_entry(&s, 0, 1, 4, 4.0f, 70.0f), TSCHED_E_SEQUENCE, 9);
    /* a frame that failed to decode */
    TEST_ASSERT_EQUAL_INT64(0, tsched_entry(&s, 0, 0, 3, 0.0f, 30.0f));
    tsched_bad_frame(&s);
    expect_entry_error(&s, tsched_errno(TSCHED_E_DECODE), TSCHED_E_DECODE, 10);
    /* none of it touched the installed table; commits of the closed transfers fail */
    TEST_ASSERT_EQUAL_INT64(
        tsched_errno(TSCHED_E_SEQUENCE),
        tsched_commit(&s, &CFG, 0, 3, tsched_checksum(0, 3, RAMP_MHZ, RAMP_CDEG)));
    TEST_ASSERT_EQUAL_INT64(1, s.rejected);
    TEST_ASSERT_EQUAL_INT64(3, s.tab[TSCHED_RAMP].n);
    TEST_ASSERT_EQUAL_INT64(1, s.committed);
    /* a new index 0 abandons an open transfer (counted) and starts afresh */
    TEST_ASSERT_EQUAL_INT64(0, tsched_entry(&s, 0, 0, 3, 0.0f, 30.0f));
    TEST_ASSERT_EQUAL_INT64(0, tsched_entry(&s, 0, 1, 3, 4.0f, 70.0f));
    TEST_ASSERT_EQUAL_INT64(0, s.abandoned);
    TEST_ASSERT_EQUAL_INT64(0, send_raw(&s, TSCHED_RAMP, 3, RAMP_MHZ, RAMP_CDEG, 0));
    TEST_ASSERT_EQUAL_INT64(1, s.abandoned);
    TEST_ASSERT_FALSE(s.rejected_flag); /* an accepted commit clears the status bit */
    TEST_ASSERT_EQUAL_INT64(TSCHED_OK, s.last_error);
}

/* A bad transfer of the ramp table: rejected with `code`, counted, flagged, and the installed
 * table (the planner's) still the one in use. */
static void expect_rejected(tsched_t *s, int rc, int code, uint32_t n_rejected)
{
    TEST_ASSERT_EQUAL_INT64(tsched_errno((uint8_t)code), rc);
    TEST_ASSERT_EQUAL_INT64(code, s->last_error);
    TEST_ASSERT_EQUAL_INT64(n_rejected, s->rejected);
    TEST_ASSERT_TRUE(s->rejected_flag);
    TEST_ASSERT_EQUAL_INT64(1, s->committed);
    TEST_ASSERT_EQUAL_INT64(3, s->tab[TSCHED_RAMP].n);
    TEST_ASSERT_EQUAL_MEMORY(RAMP_MHZ, s->tab[TSCHED_RAMP].speed_mhz, sizeof RAMP_MHZ);
    TEST_ASSERT_EQUAL_MEMORY(RAMP_CDEG, s->tab[TSCHED_RAMP].sp_cdegc, sizeof RAMP_CDEG);
    s->on = false;
    TEST_ASSERT_EQUAL_INT64(0, tsched_on(s, true, true));
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 70.0f, sp_at(s, 5.0f, true));
}

static void test_commit_rules(void)
{
    tsched_t s;
    with_ramp(&s);
    uint32_t n = 0;
    const uint16_t csum = tsched_checksum(0, 3, RAMP_MHZ, RAMP_CDEG);
    /* table id */
    expect_rejected(&s, tsched_commit(&s, &CFG, 2, 3, csum), TSCHED_E_TABLE, ++n);
    /* no transfer open */
    expect_rejected(&s, tsched_commit(&s, &CFG, 0, 3, csum), TSCHED_E_SEQUENCE, ++n);
    /* a transfer of the other table */
    TEST_ASSERT_EQUAL_INT64(0, tsched_entry(&s, 1, 0, 1, 0.0f, 30.0f));
    expect_rejected(&s, tsched_commit(&s, &CFG, 0, 1, csum), TSCHED_E_SEQUENCE, ++n);
    /* count differs from the transfer's */
    TEST_ASSERT_EQUAL_INT64(0, tsched_entry(&s, 0, 0, 3, 0.0f, 30.0f));
    TEST_ASSERT_EQUAL_INT64(0, tsched_entry(&s, 0, 1, 3, 4.0f, 70.0f));
    TEST_ASSERT_EQUAL_INT64(0, tsched_entry(&s, 0, 2, 3, 12.3f, 50.0f));
    expect_rejected(&s, tsched_commit(&s, &CFG, 0, 2, csum), TSCHED_E_COUNT, ++n);
    /* incomplete: 2 of 3 entries */
    TEST_ASSERT_EQUAL_INT64(0, tsched_entry(&s, 0, 0, 3, 0.0f, 30.0f));
    TEST_ASSERT_EQUAL_INT64(0, tsched_entry(&s, 0, 1, 3, 4.0f, 70.0f));
    expect_rejected(&s, tsched_commit(&s, &CFG, 0, 3, csum), TSCHED_E_INCOMPLETE, ++n);
    /* value rules */
    const struct {
        float hz[3], degc[3];
        int code;
    } bad[] = {
        {{0.0f, NAN, 12.3f}, {30.0f, 70.0f, 50.0f}, TSCHED_E_NONFINITE},
        {{0.0f, 4.0f, 12.3f}, {30.0f, INFINITY, 50.0f}, TSCHED_E_NONFINITE},
        {{0.0f, 4.0f, 12.3f}, {30.0f, 70.0f, -NAN}, TSCHED_E_NONFINITE},
        {{0.0f, -1.0f, 12.3f}, {30.0f, 70.0f, 50.0f}, TSCHED_E_SPEED},
        {{0.0f, 4.0f, 50.5f}, {30.0f, 70.0f, 50.0f}, TSCHED_E_SPEED},
        {{0.0f, 4.0f, 12.3f}, {19.99f, 70.0f, 50.0f}, TSCHED_E_SETPOINT},
        {{0.0f, 4.0f, 12.3f}, {30.0f, 85.01f, 50.0f}, TSCHED_E_SETPOINT},
        {{0.0f, 4.0f, 12.3f}, {30.0f, 100.0f, 50.0f}, TSCHED_E_SETPOINT}, /* planner max */
        {{0.5f, 4.0f, 12.3f}, {30.0f, 70.0f, 50.0f}, TSCHED_E_FIRST},
        {{0.001f, 4.0f, 12.3f}, {30.0f, 70.0f, 50.0f}, TSCHED_E_FIRST},
        {{0.0f, 4.0f, 4.0f}, {30.0f, 70.0f, 50.0f}, TSCHED_E_ORDER},
        {{0.0f, 4.0f, 3.0f}, {30.0f, 70.0f, 50.0f}, TSCHED_E_ORDER},
        {{0.0f, 4.0001f, 4.0002f}, {30.0f, 70.0f, 50.0f}, TSCHED_E_ORDER}, /* same mHz */
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; ++i) {
        expect_rejected(&s, send_f(&s, 0, 3, bad[i].hz, bad[i].degc), bad[i].code, ++n);
    }
    /* checksum: off by one, or computed for the other table */
    expect_rejected(&s, send_raw(&s, 0, 3, RAMP_MHZ, RAMP_CDEG, 1), TSCHED_E_CHECKSUM, ++n);
    for (uint8_t i = 0; i < 3; ++i) {
        TEST_ASSERT_EQUAL_INT64(
            0, tsched_entry(&s, 0, i, 3, 0.001f * (float)RAMP_MHZ[i], 0.01f * (float)RAMP_CDEG[i]));
    }
    expect_rejected(&s, tsched_commit(&s, &CFG, 0, 3, tsched_checksum(1, 3, RAMP_MHZ, RAMP_CDEG)),
                    TSCHED_E_CHECKSUM, ++n);
    /* one changed set-point (a corrupted entry that passed its frame CRC) */
    const uint16_t other[3] = {3000u, 7001u, 5000u};
    for (uint8_t i = 0; i < 3; ++i) {
        TEST_ASSERT_EQUAL_INT64(
            0, tsched_entry(&s, 0, i, 3, 0.001f * (float)RAMP_MHZ[i], 0.01f * (float)other[i]));
    }
    expect_rejected(&s, tsched_commit(&s, &CFG, 0, 3, csum), TSCHED_E_CHECKSUM, ++n);
    TEST_ASSERT_EQUAL_INT64(0, s.entry_errors);
}

static void test_no_partial_table_is_ever_active(void)
{
    tsched_t s;
    with_ramp(&s);
    TEST_ASSERT_EQUAL_INT64(0, tsched_on(&s, true, false));
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 70.0f, sp_at(&s, 5.0f, true));
    /* a new ramp table arrives entry by entry while the old one is in use */
    const uint16_t mhz[3] = {0u, 2000u, 8000u}, cdeg[3] = {4000u, 6000u, 3500u};
    for (uint8_t i = 0; i < 3; ++i) {
        TEST_ASSERT_EQUAL_INT64(
            0, tsched_entry(&s, 0, i, 3, 0.001f * (float)mhz[i], 0.01f * (float)cdeg[i]));
        TEST_ASSERT_FLOAT_WITHIN(1e-4f, 70.0f, sp_at(&s, 5.0f, true)); /* still the old table */
        TEST_ASSERT_FLOAT_WITHIN(1e-4f, 30.0f, sp_at(&s, 1.0f, true));
    }
    TEST_ASSERT_EQUAL_INT64(0, tsched_commit(&s, &CFG, 0, 3, tsched_checksum(0, 3, mhz, cdeg)));
    /* the next step uses the new table, looked up afresh */
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 60.0f, sp_at(&s, 5.0f, true));
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 40.0f, sp_at(&s, 1.0f, true));
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 35.0f, sp_at(&s, 9.0f, true));
}

static void test_on_off_clear(void)
{
    tsched_t s;
    tsched_init(&s);
    TEST_ASSERT_EQUAL_INT64(tsched_errno(TSCHED_E_NO_TABLE), tsched_on(&s, true, true));
    TEST_ASSERT_EQUAL_INT64(1, s.rejected);
    TEST_ASSERT_TRUE(s.rejected_flag);
    TEST_ASSERT_FALSE(s.on);
    TEST_ASSERT_EQUAL_INT64(0, send_raw(&s, 0, 3, RAMP_MHZ, RAMP_CDEG, 0));
    TEST_ASSERT_EQUAL_INT64(tsched_errno(TSCHED_E_FOLLOW), tsched_on(&s, false, false));
    TEST_ASSERT_EQUAL_INT64(2, s.rejected);
    TEST_ASSERT_FALSE(s.on);
    TEST_ASSERT_EQUAL_INT64(0, tsched_on(&s, false, true));
    TEST_ASSERT_TRUE(s.on);
    TEST_ASSERT_FALSE(s.follow[0]);
    TEST_ASSERT_TRUE(s.follow[1]);
    TEST_ASSERT_TRUE(tsched_step(&s, &CFG, 0.0f, true));
    tsched_off(&s);
    TEST_ASSERT_FALSE(s.on);
    TEST_ASSERT_FALSE(tsched_step(&s, &CFG, 0.0f, true));
    TEST_ASSERT_EQUAL_INT64(3, s.tab[0].n); /* tables kept */
    TEST_ASSERT_EQUAL_INT64(0, tsched_on(&s, true, true));
    s.rejected_flag = true;
    tsched_clear(&s);
    TEST_ASSERT_FALSE(s.on);
    TEST_ASSERT_FALSE(s.rejected_flag);
    TEST_ASSERT_EQUAL_INT64(0, s.tab[0].n);
    TEST_ASSERT_EQUAL_INT64(tsched_errno(TSCHED_E_NO_TABLE), tsched_on(&s, true, true));
    TEST_ASSERT_EQUAL_INT64(3, s.rejected); /* counters only grow */
    TEST_ASSERT_EQUAL_INT64(1, s.committed);
}

static void test_step_lookup_and_hysteresis(void)
{
    tsched_t s;
    with_ramp(&s);
    TEST_ASSERT_EQUAL_INT64(0, tsched_on(&s, true, true));
    /* step function: each set-point from its speed up to the next entry's */
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 30.0f, sp_at(&s, 0.0f, true));
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 30.0f, sp_at(&s, 3.999f, true));
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 70.0f, sp_at(&s, 4.0f, true)); /* up exactly at the break */
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 70.0f, sp_at(&s, 12.299f, true));
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 50.0f, sp_at(&s, 12.3f, true));
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 50.0f, sp_at(&s, 24.0f, true));
    TEST_ASSERT_EQUAL_INT64(2, s.index);
    /* back down: only below the break by the hysteresis */
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 50.0f, sp_at(&s, 12.26f, true));
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 50.0f, sp_at(&s, 12.2501f, true));
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 70.0f, sp_at(&s, 12.249f, true));
    /* estimator noise at a constant speed on a break: one change, no chatter */
    int changes = 0;
    float last = sp_at(&s, 1.0f, true);
    for (int i = 0; i < 1000; ++i) {
        const float f = 4.0f + 0.02f * (float)((i * 7919) % 21 - 10) / 10.0f; /* 4 +/- 0.02 */
        const float sp = sp_at(&s, f, true);
        changes += sp != last;
        last = sp;
    }
    TEST_ASSERT_EQUAL_INT64(1, changes);
    /* a big step down goes straight to the right entry */
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 50.0f, sp_at(&s, 13.0f, true));
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 30.0f, sp_at(&s, 1.0f, true));
    /* the table is symmetric in the speed's sign */
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 70.0f, sp_at(&s, -5.0f, true));
    /* a non-finite speed holds the set-point */
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 70.0f, sp_at(&s, NAN, true));
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 70.0f, sp_at(&s, INFINITY, true));
}

static void test_ramp_and_steady_switching(void)
{
    tsched_t s;
    with_ramp(&s);
    TEST_ASSERT_EQUAL_INT64(0, tsched_on(&s, true, true));
    /* only the ramp table: it serves both phases */
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 70.0f, sp_at(&s, 6.1f, false));
    TEST_ASSERT_EQUAL_INT64(TSCHED_RAMP, s.active);
    TEST_ASSERT_EQUAL_INT64(0, send_raw(&s, TSCHED_STEADY, 4, STEADY_MHZ, STEADY_CDEG, 0));
    /* ramp phase -> ramp table; holding -> steady table */
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 70.0f, sp_at(&s, 6.6f, true));
    TEST_ASSERT_EQUAL_INT64(TSCHED_RAMP, s.active);
    const uint32_t ch0 = s.table_changes;
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 30.0f, sp_at(&s, 6.6f, false));
    TEST_ASSERT_EQUAL_INT64(TSCHED_STEADY, s.active);
    TEST_ASSERT_EQUAL_INT64(ch0 + 1u, s.table_changes);
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 70.0f, sp_at(&s, 6.6f, true));
    TEST_ASSERT_EQUAL_INT64(ch0 + 2u, s.table_changes);
    /* the switch looks up afresh: no hysteresis carried from the other table's index. At
     * 6.52 Hz the steady table (break 6.53) gives 70 even though the ramp table's entry
     * started at 4 Hz */
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 70.0f, sp_at(&s, 6.52f, false));
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 70.0f, sp_at(&s, 12.0f, false));
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 50.0f, sp_at(&s, 20.0f, false));
    /* only the steady table: serves the ramp phase too */
    tsched_t t;
    tsched_init(&t);
    TEST_ASSERT_EQUAL_INT64(0, send_raw(&t, TSCHED_STEADY, 4, STEADY_MHZ, STEADY_CDEG, 0));
    TEST_ASSERT_EQUAL_INT64(0, tsched_on(&t, true, true));
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 70.0f, sp_at(&t, 0.0f, true));
    TEST_ASSERT_EQUAL_INT64(TSCHED_STEADY, t.active);
}

static void test_cfg_check(void)
{
    TEST_ASSERT_EQUAL_INT64(0, tsched_cfg_check(&CFG));
    tsched_cfg_t c = CFG;
    c.hyst_hz = -0.1f;
    TEST_ASSERT_EQUAL_INT64(-RIG_EINVAL, tsched_cfg_check(&c));
    c = CFG;
    c.speed_max_hz = NAN;
    TEST_ASSERT_EQUAL_INT64(-RIG_EINVAL, tsched_cfg_check(&c));
    c = CFG;
    c.speed_max_hz = 70.0f; /* beyond the 16-bit mHz range */
    TEST_ASSERT_EQUAL_INT64(-RIG_EINVAL, tsched_cfg_check(&c));
    c = CFG;
    c.sp_min_degc = 90.0f;
    TEST_ASSERT_EQUAL_INT64(-RIG_EINVAL, tsched_cfg_check(&c));
    ctrl_calib_t cal;
    ctrl_calib_default(&cal);
    TEST_ASSERT_EQUAL_INT64(0, ctrl_calib_check(&cal));
    cal.sched_hyst_hz = INFINITY;
    TEST_ASSERT_EQUAL_INT64(-RIG_EINVAL, ctrl_calib_check(&cal));
}

/* ---- in ctrl_step ---- */

typedef struct {
    ctrl_t c;
    ctrl_inputs_t in;
    ctrl_outputs_t out;
    double pos, hz;
    int k;
} rig_t;

static void rig_step(rig_t *r)
{
    r->pos += r->hz * 2000.0 * 1e-3;
    r->in.encoder_count = (uint32_t)(int64_t)floor(r->pos);
    r->in.enc_new = r->in.accel_new = true;
    const whirl_t wh = whirl(r->in.encoder_count); /* the rotor's probes and accelerometers */
    r->in.probe_x_m = wh.probe_x_m;
    r->in.probe_y_m = wh.probe_y_m;
    r->in.accel_x_m_s2 = wh.accel_x_m_s2;
    r->in.accel_y_m_s2 = wh.accel_y_m_s2;
    r->in.tc_new = (r->k % 10) == 0;
    const float flicker = ((r->k / 10) % 2 != 0) ? 0.01f : 0.0f;
    r->in.tc_degc[0] = r->in.tc_degc[1] = 25.0f + flicker;
    ctrl_step(&r->c, &r->in, 0.001f, &r->out);
    r->in.cmd_new = false;
    r->in.sp_new = false;
    ++r->k;
}

/* the shaft follows the controller's reference exactly (the plant is not under test) */
static void rig_run(rig_t *r, int n)
{
    for (int i = 0; i < n; ++i) {
        r->hz = (double)r->c.ramp.out;
        rig_step(r);
    }
}

static void send_table_ctrl(ctrl_t *c, uint8_t table, uint8_t n, const uint16_t *mhz,
                            const uint16_t *cdeg)
{
    for (uint8_t i = 0; i < n; ++i) {
        TEST_ASSERT_EQUAL_INT64(
            0, ctrl_sched_entry(c, table, i, n, 0.001f * (float)mhz[i], 0.01f * (float)cdeg[i]));
    }
    TEST_ASSERT_EQUAL_INT64(0, ctrl_sched_op(c, TSCHED_OP_COMMIT, table, n,
                                             tsched_checksum(table, n, mhz, cdeg), 0, 0));
}

static void test_ctrl_follows_schedule(void)
{
    static rig_t r;
    memset(&r, 0, sizeof r);
    TEST_ASSERT_EQUAL_INT64(-RIG_EINVAL, ctrl_init(&r.c, NULL));
    /* no chamber physics here: the thermocouples do not answer the heaters, which the heater
     * guard rightly calls failed heaters (it is tested in test_fw_heater_guard.c) */
    ctrl_calib_t cal;
    ctrl_calib_default(&cal);
    cal.heater_fail_K = cal.heater_stuck_K = cal.chamber_xcheck_K = 1.0e6f;
    TEST_ASSERT_EQUAL_INT64(0, ctrl_init(&r.c, &cal));
    r.in.sensors_fresh = r.in.thermo_fresh = r.in.plant_alive = true;
    r.pos = 1.0e6;
    rig_run(&r, 150);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_IDLE, r.c.sup.state);
    TEST_ASSERT_EQUAL_INT64(tsched_errno(TSCHED_E_NO_TABLE),
                            ctrl_sched_op(&r.c, TSCHED_OP_ON, 0, 0, 0, true, true));
    TEST_ASSERT_EQUAL_INT64(tsched_errno(TSCHED_E_OP), ctrl_sched_op(&r.c, 7, 0, 0, 0, true, true));
    send_table_ctrl(&r.c, TSCHED_RAMP, 3, RAMP_MHZ, RAMP_CDEG);
    send_table_ctrl(&r.c, TSCHED_STEADY, 4, STEADY_MHZ, STEADY_CDEG);
    TEST_ASSERT_EQUAL_INT64(0, ctrl_sched_op(&r.c, TSCHED_OP_ON, 0, 0, 0, true, false));
    rig_run(&r, 1);
    /* at rest: the ramp table's first entry; only chamber A follows, and is switched on */
    TEST_ASSERT_TRUE(r.c.ch[0].enabled);
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 30.0f, r.c.ch[0].target_degc);
    TEST_ASSERT_FALSE(r.c.ch[1].enabled);
    /* the scheduled chamber shapes its reference in fast mode, the other does not */
    TEST_ASSERT_TRUE(r.c.ch[0].fast);
    TEST_ASSERT_FALSE(r.c.ch[1].fast);
    /* RUN 0 -> 8 Hz at 2 Hz/s: accelerating, the ramp table by the estimated speed */
    r.in.cmd_new = true;
    r.in.cmd_request = CTRL_REQ_RUN;
    r.in.cmd_target_hz = 8.0f;
    r.in.cmd_ramp_hz_s = 2.0f;
    int checked = 0;
    for (int i = 0; i < 4100; ++i) {
        rig_run(&r, 1);
        const float f = r.c.speed_hz;
        if (f < 3.95f || (f > 4.05f && r.c.ramp.acc > 0.0f)) {
            TEST_ASSERT_FLOAT_WITHIN(1e-4f, f < 4.0f ? 30.0f : 70.0f, r.c.ch[0].target_degc);
            ++checked;
        }
    }
    TEST_ASSERT_TRUE(checked > 3000);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_RUN, r.c.sup.state);
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, 8.0f, r.c.ramp.out);
    /* on the target: the steady table (8 Hz -> 30 degC) */
    rig_run(&r, 10);
    TEST_ASSERT_EQUAL_INT64(TSCHED_STEADY, r.c.sched.active);
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 30.0f, r.c.ch[0].target_degc);
    /* HOLD is steady too; a host set-point turns the schedule off and wins */
    r.in.cmd_new = true;
    r.in.cmd_request = CTRL_REQ_HOLD;
    rig_run(&r, 5);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_HOLD, r.c.sup.state);
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 30.0f, r.c.ch[0].target_degc);
    r.in.sp_new = true;
    r.in.sp_enable[0] = r.in.sp_enable[1] = true;
    r.in.sp_tref_degc[0] = r.in.sp_tref_degc[1] = 45.0f;
    rig_run(&r, 5);
    TEST_ASSERT_FALSE(r.c.sched.on);
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 45.0f, r.c.ch[0].target_degc);
    TEST_ASSERT_FALSE(r.c.ch[0].fast); /* a host set-point: the normal shaping */
    /* on again; an e-stop (FAULT) turns it off, the tables stay */
    TEST_ASSERT_EQUAL_INT64(0, ctrl_sched_op(&r.c, TSCHED_OP_ON, 0, 0, 0, true, true));
    rig_run(&r, 2);
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 30.0f, r.c.ch[1].target_degc);
    TEST_ASSERT_TRUE(r.c.ch[0].fast && r.c.ch[1].fast);
    r.in.estop = true;
    rig_run(&r, 1);
    TEST_ASSERT_EQUAL_INT64(CTRL_STATE_FAULT, r.c.sup.state);
    TEST_ASSERT_FALSE(r.c.sched.on);
    rig_run(&r, 1);
    TEST_ASSERT_FALSE(r.c.ch[0].fast || r.c.ch[1].fast);
    TEST_ASSERT_EQUAL_INT64(3, r.c.sched.tab[TSCHED_RAMP].n);
    /* CLEAR drops the tables */
    TEST_ASSERT_EQUAL_INT64(0, ctrl_sched_op(&r.c, TSCHED_OP_CLEAR, 0, 0, 0, false, false));
    TEST_ASSERT_EQUAL_INT64(0, r.c.sched.tab[TSCHED_STEADY].n);
    TEST_ASSERT_EQUAL_INT64(0, ctrl_sched_op(&r.c, TSCHED_OP_OFF, 0, 0, 0, false, false));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_crc16_check_value_and_layout);
    RUN_TEST(test_good_table_installs);
    RUN_TEST(test_entry_rules);
    RUN_TEST(test_commit_rules);
    RUN_TEST(test_no_partial_table_is_ever_active);
    RUN_TEST(test_on_off_clear);
    RUN_TEST(test_step_lookup_and_hysteresis);
    RUN_TEST(test_ramp_and_steady_switching);
    RUN_TEST(test_cfg_check);
    RUN_TEST(test_ctrl_follows_schedule);
    return UNITY_END();
}
