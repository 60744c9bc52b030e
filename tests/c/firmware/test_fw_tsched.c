/* Unit tests of firmware/core/tsched (speed-scheduled chamber set-points) and its use in
 * ctrl_step: CRC-16 check value, every entry and commit validation rule (counted, status bit,
 * installed table untouched), double buffering, ON/OFF/CLEAR, step look-up with hysteresis,
 * ramp/steady table switching, NaN speed, and in ctrl_step: the set-points following the
 * table by the estimated speed and the ramp phase, off on a host set-point and on FAULT. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "ctrl.h"
#include "tsched.h"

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
    assert_int_equal(send_raw(s, TSCHED_RAMP, 3, RAMP_MHZ, RAMP_CDEG, 0), 0);
}

static float sp_at(tsched_t *s, float hz, bool ramp_phase)
{
    assert_true(tsched_step(s, &CFG, hz, ramp_phase));
    return s->setpoint_degc;
}

static void test_crc16_check_value_and_layout(void **state)
{
    (void)state;
    assert_int_equal(tsched_crc16((const uint8_t *)"123456789", 9), 0x29B1);
    assert_int_equal(tsched_crc16(NULL, 0), 0xFFFF);
    /* table 0, count 2, entries (0 mHz, 3000), (4000 mHz = 0x0FA0, 7000 = 0x1B58) LE */
    const uint8_t bytes[] = {0, 2, 0x00, 0x00, 0xB8, 0x0B, 0xA0, 0x0F, 0x58, 0x1B};
    const uint16_t mhz[2] = {0u, 4000u}, cdeg[2] = {3000u, 7000u};
    assert_int_equal(tsched_checksum(0, 2, mhz, cdeg), tsched_crc16(bytes, sizeof bytes));
    /* table id and count are covered */
    assert_int_not_equal(tsched_checksum(1, 2, mhz, cdeg), tsched_checksum(0, 2, mhz, cdeg));
}

static void test_good_table_installs(void **state)
{
    (void)state;
    tsched_t s;
    with_ramp(&s);
    assert_int_equal(s.tab[TSCHED_RAMP].n, 3);
    assert_int_equal(s.tab[TSCHED_RAMP].speed_mhz[2], 12300);
    assert_int_equal(s.tab[TSCHED_RAMP].sp_cdegc[1], 7000);
    assert_int_equal(s.tab[TSCHED_STEADY].n, 0);
    assert_int_equal(s.committed, 1);
    assert_int_equal(s.rejected, 0);
    assert_int_equal(s.entry_errors, 0);
    assert_false(s.rejected_flag);
    assert_false(s.on); /* installing does not turn it on */
    assert_false(tsched_step(&s, &CFG, 5.0f, true));
    /* a 16-entry table is the largest */
    float hz[16], degc[16];
    for (int i = 0; i < 16; ++i) {
        hz[i] = 0.5f * (float)i;
        degc[i] = 20.0f + 4.0f * (float)i;
    }
    assert_int_equal(send_f(&s, TSCHED_STEADY, 16, hz, degc), 0);
    assert_int_equal(s.tab[TSCHED_STEADY].n, 16);
    assert_int_equal(s.tab[TSCHED_STEADY].sp_cdegc[15], 8000);
}

static void expect_entry_error(tsched_t *s, int rc, int code, uint32_t errors)
{
    assert_int_equal(rc, -code);
    assert_int_equal(s->last_error, code);
    assert_int_equal(s->entry_errors, errors);
    assert_true(s->rejected_flag);
    assert_false(s->st_open);
}

static void test_entry_rules(void **state)
{
    (void)state;
    tsched_t s;
    with_ramp(&s);
    expect_entry_error(&s, tsched_entry(&s, 2, 0, 3, 0.0f, 30.0f), TSCHED_E_TABLE, 1);
    expect_entry_error(&s, tsched_entry(&s, 0, 0, 0, 0.0f, 30.0f), TSCHED_E_COUNT, 2);
    expect_entry_error(&s, tsched_entry(&s, 0, 0, 17, 0.0f, 30.0f), TSCHED_E_COUNT, 3);
    expect_entry_error(&s, tsched_entry(&s, 0, 3, 3, 0.0f, 30.0f), TSCHED_E_INDEX, 4);
    /* index > 0 without an open transfer */
    expect_entry_error(&s, tsched_entry(&s, 0, 1, 3, 4.0f, 70.0f), TSCHED_E_SEQUENCE, 5);
    /* out of order (index 2 after 0) */
    assert_int_equal(tsched_entry(&s, 0, 0, 3, 0.0f, 30.0f), 0);
    expect_entry_error(&s, tsched_entry(&s, 0, 2, 3, 4.0f, 70.0f), TSCHED_E_SEQUENCE, 6);
    /* the refused entry closed the transfer: index 1 now is out of sequence too */
    expect_entry_error(&s, tsched_entry(&s, 0, 1, 3, 4.0f, 70.0f), TSCHED_E_SEQUENCE, 7);
    /* another table or count in the middle of a transfer */
    assert_int_equal(tsched_entry(&s, 0, 0, 3, 0.0f, 30.0f), 0);
    expect_entry_error(&s, tsched_entry(&s, 1, 1, 3, 4.0f, 70.0f), TSCHED_E_SEQUENCE, 8);
    assert_int_equal(tsched_entry(&s, 0, 0, 3, 0.0f, 30.0f), 0);
    expect_entry_error(&s, tsched_entry(&s, 0, 1, 4, 4.0f, 70.0f), TSCHED_E_SEQUENCE, 9);
    /* a frame that failed to decode */
    assert_int_equal(tsched_entry(&s, 0, 0, 3, 0.0f, 30.0f), 0);
    tsched_bad_frame(&s);
    expect_entry_error(&s, -TSCHED_E_DECODE, TSCHED_E_DECODE, 10);
    /* none of it touched the installed table; commits of the closed transfers fail */
    assert_int_equal(tsched_commit(&s, &CFG, 0, 3, tsched_checksum(0, 3, RAMP_MHZ, RAMP_CDEG)),
                     -TSCHED_E_SEQUENCE);
    assert_int_equal(s.rejected, 1);
    assert_int_equal(s.tab[TSCHED_RAMP].n, 3);
    assert_int_equal(s.committed, 1);
    /* a new index 0 abandons an open transfer (counted) and starts afresh */
    assert_int_equal(tsched_entry(&s, 0, 0, 3, 0.0f, 30.0f), 0);
    assert_int_equal(tsched_entry(&s, 0, 1, 3, 4.0f, 70.0f), 0);
    assert_int_equal(s.abandoned, 0);
    assert_int_equal(send_raw(&s, TSCHED_RAMP, 3, RAMP_MHZ, RAMP_CDEG, 0), 0);
    assert_int_equal(s.abandoned, 1);
    assert_false(s.rejected_flag); /* an accepted commit clears the status bit */
    assert_int_equal(s.last_error, TSCHED_OK);
}

/* A bad transfer of the ramp table: rejected with `code`, counted, flagged, and the installed
 * table (the planner's) still the one in use. */
static void expect_rejected(tsched_t *s, int rc, int code, uint32_t n_rejected)
{
    assert_int_equal(rc, -code);
    assert_int_equal(s->last_error, code);
    assert_int_equal(s->rejected, n_rejected);
    assert_true(s->rejected_flag);
    assert_int_equal(s->committed, 1);
    assert_int_equal(s->tab[TSCHED_RAMP].n, 3);
    assert_memory_equal(s->tab[TSCHED_RAMP].speed_mhz, RAMP_MHZ, sizeof RAMP_MHZ);
    assert_memory_equal(s->tab[TSCHED_RAMP].sp_cdegc, RAMP_CDEG, sizeof RAMP_CDEG);
    s->on = false;
    assert_int_equal(tsched_on(s, true, true), 0);
    assert_float_equal(sp_at(s, 5.0f, true), 70.0f, 1e-4f);
}

static void test_commit_rules(void **state)
{
    (void)state;
    tsched_t s;
    with_ramp(&s);
    uint32_t n = 0;
    const uint16_t csum = tsched_checksum(0, 3, RAMP_MHZ, RAMP_CDEG);
    /* table id */
    expect_rejected(&s, tsched_commit(&s, &CFG, 2, 3, csum), TSCHED_E_TABLE, ++n);
    /* no transfer open */
    expect_rejected(&s, tsched_commit(&s, &CFG, 0, 3, csum), TSCHED_E_SEQUENCE, ++n);
    /* a transfer of the other table */
    assert_int_equal(tsched_entry(&s, 1, 0, 1, 0.0f, 30.0f), 0);
    expect_rejected(&s, tsched_commit(&s, &CFG, 0, 1, csum), TSCHED_E_SEQUENCE, ++n);
    /* count differs from the transfer's */
    assert_int_equal(tsched_entry(&s, 0, 0, 3, 0.0f, 30.0f), 0);
    assert_int_equal(tsched_entry(&s, 0, 1, 3, 4.0f, 70.0f), 0);
    assert_int_equal(tsched_entry(&s, 0, 2, 3, 12.3f, 50.0f), 0);
    expect_rejected(&s, tsched_commit(&s, &CFG, 0, 2, csum), TSCHED_E_COUNT, ++n);
    /* incomplete: 2 of 3 entries */
    assert_int_equal(tsched_entry(&s, 0, 0, 3, 0.0f, 30.0f), 0);
    assert_int_equal(tsched_entry(&s, 0, 1, 3, 4.0f, 70.0f), 0);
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
        assert_int_equal(
            tsched_entry(&s, 0, i, 3, 0.001f * (float)RAMP_MHZ[i], 0.01f * (float)RAMP_CDEG[i]), 0);
    }
    expect_rejected(&s, tsched_commit(&s, &CFG, 0, 3, tsched_checksum(1, 3, RAMP_MHZ, RAMP_CDEG)),
                    TSCHED_E_CHECKSUM, ++n);
    /* one changed set-point (a corrupted entry that passed its frame CRC) */
    const uint16_t other[3] = {3000u, 7001u, 5000u};
    for (uint8_t i = 0; i < 3; ++i) {
        assert_int_equal(
            tsched_entry(&s, 0, i, 3, 0.001f * (float)RAMP_MHZ[i], 0.01f * (float)other[i]), 0);
    }
    expect_rejected(&s, tsched_commit(&s, &CFG, 0, 3, csum), TSCHED_E_CHECKSUM, ++n);
    assert_int_equal(s.entry_errors, 0);
}

static void test_no_partial_table_is_ever_active(void **state)
{
    (void)state;
    tsched_t s;
    with_ramp(&s);
    assert_int_equal(tsched_on(&s, true, false), 0);
    assert_float_equal(sp_at(&s, 5.0f, true), 70.0f, 1e-4f);
    /* a new ramp table arrives entry by entry while the old one is in use */
    const uint16_t mhz[3] = {0u, 2000u, 8000u}, cdeg[3] = {4000u, 6000u, 3500u};
    for (uint8_t i = 0; i < 3; ++i) {
        assert_int_equal(tsched_entry(&s, 0, i, 3, 0.001f * (float)mhz[i], 0.01f * (float)cdeg[i]),
                         0);
        assert_float_equal(sp_at(&s, 5.0f, true), 70.0f, 1e-4f); /* still the old table */
        assert_float_equal(sp_at(&s, 1.0f, true), 30.0f, 1e-4f);
    }
    assert_int_equal(tsched_commit(&s, &CFG, 0, 3, tsched_checksum(0, 3, mhz, cdeg)), 0);
    /* the next step uses the new table, looked up afresh */
    assert_float_equal(sp_at(&s, 5.0f, true), 60.0f, 1e-4f);
    assert_float_equal(sp_at(&s, 1.0f, true), 40.0f, 1e-4f);
    assert_float_equal(sp_at(&s, 9.0f, true), 35.0f, 1e-4f);
}

static void test_on_off_clear(void **state)
{
    (void)state;
    tsched_t s;
    tsched_init(&s);
    assert_int_equal(tsched_on(&s, true, true), -TSCHED_E_NO_TABLE);
    assert_int_equal(s.rejected, 1);
    assert_true(s.rejected_flag);
    assert_false(s.on);
    assert_int_equal(send_raw(&s, 0, 3, RAMP_MHZ, RAMP_CDEG, 0), 0);
    assert_int_equal(tsched_on(&s, false, false), -TSCHED_E_FOLLOW);
    assert_int_equal(s.rejected, 2);
    assert_false(s.on);
    assert_int_equal(tsched_on(&s, false, true), 0);
    assert_true(s.on);
    assert_false(s.follow[0]);
    assert_true(s.follow[1]);
    assert_true(tsched_step(&s, &CFG, 0.0f, true));
    tsched_off(&s);
    assert_false(s.on);
    assert_false(tsched_step(&s, &CFG, 0.0f, true));
    assert_int_equal(s.tab[0].n, 3); /* tables kept */
    assert_int_equal(tsched_on(&s, true, true), 0);
    s.rejected_flag = true;
    tsched_clear(&s);
    assert_false(s.on);
    assert_false(s.rejected_flag);
    assert_int_equal(s.tab[0].n, 0);
    assert_int_equal(tsched_on(&s, true, true), -TSCHED_E_NO_TABLE);
    assert_int_equal(s.rejected, 3); /* counters only grow */
    assert_int_equal(s.committed, 1);
}

static void test_step_lookup_and_hysteresis(void **state)
{
    (void)state;
    tsched_t s;
    with_ramp(&s);
    assert_int_equal(tsched_on(&s, true, true), 0);
    /* step function: each set-point from its speed up to the next entry's */
    assert_float_equal(sp_at(&s, 0.0f, true), 30.0f, 1e-4f);
    assert_float_equal(sp_at(&s, 3.999f, true), 30.0f, 1e-4f);
    assert_float_equal(sp_at(&s, 4.0f, true), 70.0f, 1e-4f); /* up exactly at the break */
    assert_float_equal(sp_at(&s, 12.299f, true), 70.0f, 1e-4f);
    assert_float_equal(sp_at(&s, 12.3f, true), 50.0f, 1e-4f);
    assert_float_equal(sp_at(&s, 24.0f, true), 50.0f, 1e-4f);
    assert_int_equal(s.index, 2);
    /* back down: only below the break by the hysteresis */
    assert_float_equal(sp_at(&s, 12.26f, true), 50.0f, 1e-4f);
    assert_float_equal(sp_at(&s, 12.2501f, true), 50.0f, 1e-4f);
    assert_float_equal(sp_at(&s, 12.249f, true), 70.0f, 1e-4f);
    /* estimator noise at a constant speed on a break: one change, no chatter */
    int changes = 0;
    float last = sp_at(&s, 1.0f, true);
    for (int i = 0; i < 1000; ++i) {
        const float f = 4.0f + 0.02f * (float)((i * 7919) % 21 - 10) / 10.0f; /* 4 +/- 0.02 */
        const float sp = sp_at(&s, f, true);
        changes += sp != last;
        last = sp;
    }
    assert_int_equal(changes, 1);
    /* a big step down goes straight to the right entry */
    assert_float_equal(sp_at(&s, 13.0f, true), 50.0f, 1e-4f);
    assert_float_equal(sp_at(&s, 1.0f, true), 30.0f, 1e-4f);
    /* the table is symmetric in the speed's sign */
    assert_float_equal(sp_at(&s, -5.0f, true), 70.0f, 1e-4f);
    /* a non-finite speed holds the set-point */
    assert_float_equal(sp_at(&s, NAN, true), 70.0f, 1e-4f);
    assert_float_equal(sp_at(&s, INFINITY, true), 70.0f, 1e-4f);
}

static void test_ramp_and_steady_switching(void **state)
{
    (void)state;
    tsched_t s;
    with_ramp(&s);
    assert_int_equal(tsched_on(&s, true, true), 0);
    /* only the ramp table: it serves both phases */
    assert_float_equal(sp_at(&s, 6.1f, false), 70.0f, 1e-4f);
    assert_int_equal(s.active, TSCHED_RAMP);
    assert_int_equal(send_raw(&s, TSCHED_STEADY, 4, STEADY_MHZ, STEADY_CDEG, 0), 0);
    /* ramp phase -> ramp table; holding -> steady table */
    assert_float_equal(sp_at(&s, 6.6f, true), 70.0f, 1e-4f);
    assert_int_equal(s.active, TSCHED_RAMP);
    const uint32_t ch0 = s.table_changes;
    assert_float_equal(sp_at(&s, 6.6f, false), 30.0f, 1e-4f);
    assert_int_equal(s.active, TSCHED_STEADY);
    assert_int_equal(s.table_changes, ch0 + 1u);
    assert_float_equal(sp_at(&s, 6.6f, true), 70.0f, 1e-4f);
    assert_int_equal(s.table_changes, ch0 + 2u);
    /* the switch looks up afresh: no hysteresis carried from the other table's index. At
     * 6.52 Hz the steady table (break 6.53) gives 70 even though the ramp table's entry
     * started at 4 Hz */
    assert_float_equal(sp_at(&s, 6.52f, false), 70.0f, 1e-4f);
    assert_float_equal(sp_at(&s, 12.0f, false), 70.0f, 1e-4f);
    assert_float_equal(sp_at(&s, 20.0f, false), 50.0f, 1e-4f);
    /* only the steady table: serves the ramp phase too */
    tsched_t t;
    tsched_init(&t);
    assert_int_equal(send_raw(&t, TSCHED_STEADY, 4, STEADY_MHZ, STEADY_CDEG, 0), 0);
    assert_int_equal(tsched_on(&t, true, true), 0);
    assert_float_equal(sp_at(&t, 0.0f, true), 70.0f, 1e-4f);
    assert_int_equal(t.active, TSCHED_STEADY);
}

static void test_cfg_check(void **state)
{
    (void)state;
    assert_int_equal(tsched_cfg_check(&CFG), 0);
    tsched_cfg_t c = CFG;
    c.hyst_hz = -0.1f;
    assert_int_equal(tsched_cfg_check(&c), -1);
    c = CFG;
    c.speed_max_hz = NAN;
    assert_int_equal(tsched_cfg_check(&c), -1);
    c = CFG;
    c.speed_max_hz = 70.0f; /* beyond the 16-bit mHz range */
    assert_int_equal(tsched_cfg_check(&c), -1);
    c = CFG;
    c.sp_min_degc = 90.0f;
    assert_int_equal(tsched_cfg_check(&c), -1);
    ctrl_calib_t cal;
    ctrl_calib_default(&cal);
    assert_int_equal(ctrl_calib_check(&cal), 0);
    cal.sched_hyst_hz = INFINITY;
    assert_int_equal(ctrl_calib_check(&cal), -1);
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
    r->in.enc_new = true;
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
        assert_int_equal(
            ctrl_sched_entry(c, table, i, n, 0.001f * (float)mhz[i], 0.01f * (float)cdeg[i]), 0);
    }
    assert_int_equal(
        ctrl_sched_op(c, TSCHED_OP_COMMIT, table, n, tsched_checksum(table, n, mhz, cdeg), 0, 0),
        0);
}

static void test_ctrl_follows_schedule(void **state)
{
    (void)state;
    static rig_t r;
    memset(&r, 0, sizeof r);
    assert_int_equal(ctrl_init(&r.c, NULL), -1);
    r.in.sensors_fresh = r.in.thermo_fresh = r.in.plant_alive = true;
    r.pos = 1.0e6;
    rig_run(&r, 150);
    assert_int_equal(r.c.sup.state, CTRL_STATE_IDLE);
    assert_int_equal(ctrl_sched_op(&r.c, TSCHED_OP_ON, 0, 0, 0, true, true), -TSCHED_E_NO_TABLE);
    assert_int_equal(ctrl_sched_op(&r.c, 7, 0, 0, 0, true, true), -TSCHED_E_OP);
    send_table_ctrl(&r.c, TSCHED_RAMP, 3, RAMP_MHZ, RAMP_CDEG);
    send_table_ctrl(&r.c, TSCHED_STEADY, 4, STEADY_MHZ, STEADY_CDEG);
    assert_int_equal(ctrl_sched_op(&r.c, TSCHED_OP_ON, 0, 0, 0, true, false), 0);
    rig_run(&r, 1);
    /* at rest: the ramp table's first entry; only chamber A follows, and is switched on */
    assert_true(r.c.ch[0].enabled);
    assert_float_equal(r.c.ch[0].target_degc, 30.0f, 1e-4f);
    assert_false(r.c.ch[1].enabled);
    /* the scheduled chamber shapes its reference in fast mode, the other does not */
    assert_true(r.c.ch[0].fast);
    assert_false(r.c.ch[1].fast);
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
            assert_float_equal(r.c.ch[0].target_degc, f < 4.0f ? 30.0f : 70.0f, 1e-4f);
            ++checked;
        }
    }
    assert_true(checked > 3000);
    assert_int_equal(r.c.sup.state, CTRL_STATE_RUN);
    assert_float_equal(r.c.ramp.out, 8.0f, 1e-5f);
    /* on the target: the steady table (8 Hz -> 30 degC) */
    rig_run(&r, 10);
    assert_int_equal(r.c.sched.active, TSCHED_STEADY);
    assert_float_equal(r.c.ch[0].target_degc, 30.0f, 1e-4f);
    /* HOLD is steady too; a host set-point turns the schedule off and wins */
    r.in.cmd_new = true;
    r.in.cmd_request = CTRL_REQ_HOLD;
    rig_run(&r, 5);
    assert_int_equal(r.c.sup.state, CTRL_STATE_HOLD);
    assert_float_equal(r.c.ch[0].target_degc, 30.0f, 1e-4f);
    r.in.sp_new = true;
    r.in.sp_enable[0] = r.in.sp_enable[1] = true;
    r.in.sp_tref_degc[0] = r.in.sp_tref_degc[1] = 45.0f;
    rig_run(&r, 5);
    assert_false(r.c.sched.on);
    assert_float_equal(r.c.ch[0].target_degc, 45.0f, 1e-4f);
    assert_false(r.c.ch[0].fast); /* a host set-point: the normal shaping */
    /* on again; an e-stop (FAULT) turns it off, the tables stay */
    assert_int_equal(ctrl_sched_op(&r.c, TSCHED_OP_ON, 0, 0, 0, true, true), 0);
    rig_run(&r, 2);
    assert_float_equal(r.c.ch[1].target_degc, 30.0f, 1e-4f);
    assert_true(r.c.ch[0].fast && r.c.ch[1].fast);
    r.in.estop = true;
    rig_run(&r, 1);
    assert_int_equal(r.c.sup.state, CTRL_STATE_FAULT);
    assert_false(r.c.sched.on);
    rig_run(&r, 1);
    assert_false(r.c.ch[0].fast || r.c.ch[1].fast);
    assert_int_equal(r.c.sched.tab[TSCHED_RAMP].n, 3);
    /* CLEAR drops the tables */
    assert_int_equal(ctrl_sched_op(&r.c, TSCHED_OP_CLEAR, 0, 0, 0, false, false), 0);
    assert_int_equal(r.c.sched.tab[TSCHED_STEADY].n, 0);
    assert_int_equal(ctrl_sched_op(&r.c, TSCHED_OP_OFF, 0, 0, 0, false, false), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_crc16_check_value_and_layout),
        cmocka_unit_test(test_good_table_installs),
        cmocka_unit_test(test_entry_rules),
        cmocka_unit_test(test_commit_rules),
        cmocka_unit_test(test_no_partial_table_is_ever_active),
        cmocka_unit_test(test_on_off_clear),
        cmocka_unit_test(test_step_lookup_and_hysteresis),
        cmocka_unit_test(test_ramp_and_steady_switching),
        cmocka_unit_test(test_cfg_check),
        cmocka_unit_test(test_ctrl_follows_schedule),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
