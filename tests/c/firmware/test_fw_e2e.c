/* Unit tests of firmware/protocol/rig_e2e: CRC-8, protect, every kind of bad frame. */
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "unity.h"

#include "rig_e2e.h"

enum { ID_A = 0x110, ID_B = 0x030 };

static const rig_e2e_rx_spec_t SPEC[] = {
    {.can_id = ID_A, .timeout_us = 5000u},
    {.can_id = ID_B, .timeout_us = 0u},
};

static void frame(uint32_t id, uint8_t *buf, uint8_t *alive, uint8_t fill)
{
    for (unsigned i = 0; i < 8u; ++i) {
        buf[i] = (uint8_t)(fill + i);
    }
    buf[1] = 0xA0u; /* high nibble belongs to a signal and must survive protect() */
    rig_e2e_protect(id, buf, alive);
}

static void test_crc8_check_value(void)
{
    const uint8_t check[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
    TEST_ASSERT_EQUAL_INT64(0x4B, rig_e2e_crc8(check, sizeof check));
    const uint8_t zeros[4] = {0};
    TEST_ASSERT_EQUAL_INT64(0x59, rig_e2e_crc8(zeros, sizeof zeros));
}

/* the bitwise definition of the CRC, independent of the library's table */
static uint8_t crc8_bitwise(const uint8_t *d, size_t n)
{
    uint8_t crc = 0xFFu;
    for (size_t i = 0; i < n; ++i) {
        crc = (uint8_t)(crc ^ d[i]);
        for (int b = 0; b < 8; ++b) {
            const int top = (crc & 0x80u) != 0u;
            crc = (uint8_t)(crc << 1);
            if (top) {
                crc = (uint8_t)(crc ^ 0x1Du);
            }
        }
    }
    return (uint8_t)(crc ^ 0xFFu);
}

static void test_crc8_table_matches_definition(void)
{
    uint8_t buf[3];
    for (unsigned a = 0; a < 256u; ++a) {
        buf[0] = (uint8_t)a;
        buf[1] = (uint8_t)(a * 7u + 3u);
        buf[2] = (uint8_t)~a;
        TEST_ASSERT_EQUAL_INT64(crc8_bitwise(buf, 1), rig_e2e_crc8(buf, 1));
        TEST_ASSERT_EQUAL_INT64(crc8_bitwise(buf, 3), rig_e2e_crc8(buf, 3));
    }
}

static void test_frame_crc_covers_id_and_bytes_1_to_7(void)
{
    uint8_t p[8] = {0, 1, 2, 3, 4, 5, 6, 7};
    const uint8_t ref[9] = {(uint8_t)(ID_A & 0xFF), (uint8_t)(ID_A >> 8), 1, 2, 3, 4, 5, 6, 7};
    TEST_ASSERT_EQUAL_INT64(rig_e2e_crc8(ref, sizeof ref), rig_e2e_frame_crc(ID_A, p));
    const uint8_t c = rig_e2e_frame_crc(ID_A, p);
    p[0] = 0x55; /* byte 0 is the CRC itself: not covered */
    TEST_ASSERT_EQUAL_INT64(c, rig_e2e_frame_crc(ID_A, p));
    TEST_ASSERT_NOT_EQUAL(c, rig_e2e_frame_crc(ID_A + 1u, p));
    for (unsigned i = 1; i < 8u; ++i) {
        p[i] ^= 0x01u;
        TEST_ASSERT_NOT_EQUAL(c, rig_e2e_frame_crc(ID_A, p));
        p[i] ^= 0x01u;
    }
}

static void test_protect_writes_counter_and_wraps(void)
{
    uint8_t alive = 14u;
    uint8_t p[8];
    frame(ID_A, p, &alive, 0);
    TEST_ASSERT_EQUAL_INT64(0xAE, p[1]);
    TEST_ASSERT_EQUAL_INT64(15, alive);
    frame(ID_A, p, &alive, 0);
    TEST_ASSERT_EQUAL_INT64(15, rig_e2e_alive(p));
    TEST_ASSERT_EQUAL_INT64(0, alive);
    TEST_ASSERT_EQUAL_INT64(rig_e2e_frame_crc(ID_A, p), p[0]);
}

static void test_init_rejects_bad_tables(void)
{
    rig_e2e_rx_t rx;
    const rig_e2e_rx_spec_t dup[] = {{0x100, 0}, {0x100, 0}};
    const rig_e2e_rx_spec_t ext[] = {{0x800, 0}};
    TEST_ASSERT_EQUAL_INT64(RIG_E2E_ERR_ARG, rig_e2e_rx_init(&rx, dup, 2));
    TEST_ASSERT_EQUAL_INT64(RIG_E2E_ERR_ARG, rig_e2e_rx_init(&rx, ext, 1));
    TEST_ASSERT_EQUAL_INT64(RIG_E2E_ERR_ARG, rig_e2e_rx_init(&rx, SPEC, 0));
    TEST_ASSERT_EQUAL_INT64(RIG_E2E_ERR_ARG, rig_e2e_rx_init(&rx, SPEC, RIG_E2E_MAX_RX + 1u));
    TEST_ASSERT_EQUAL_INT64(0, rig_e2e_rx_init(&rx, SPEC, 2));
    TEST_ASSERT_FALSE(rig_e2e_rx_fresh(&rx, 0));
    TEST_ASSERT_EQUAL_INT64(1, rig_e2e_rx_find(&rx, ID_B));
    TEST_ASSERT_EQUAL_INT64(-RIG_ENOENT, rig_e2e_rx_find(&rx, 0x7FF));
}

static void test_accepts_good_sequence(void)
{
    rig_e2e_rx_t rx;
    TEST_ASSERT_EQUAL_INT64(0, rig_e2e_rx_init(&rx, SPEC, 2));
    uint8_t alive = 9u; /* any start value: first frame resynchronises */
    uint8_t p[8];
    for (uint32_t t = 0; t < 40u; ++t) {
        frame(ID_A, p, &alive, (uint8_t)t);
        TEST_ASSERT_EQUAL_INT64(0, rig_e2e_rx_accept(&rx, ID_A, p, 8, t * 1000u));
    }
    TEST_ASSERT_TRUE(rig_e2e_rx_fresh(&rx, 0));
    TEST_ASSERT_EQUAL_INT64(40, rx.cnt.accepted);
    TEST_ASSERT_EQUAL_INT64(0, rig_e2e_error_total(&rx.cnt));
}

static void test_rejects_and_counts_each_bad_kind(void)
{
    rig_e2e_rx_t rx;
    TEST_ASSERT_EQUAL_INT64(0, rig_e2e_rx_init(&rx, SPEC, 2));
    uint8_t alive = 0u;
    uint8_t p[8];
    frame(ID_A, p, &alive, 1);
    TEST_ASSERT_EQUAL_INT64(0, rig_e2e_rx_accept(&rx, ID_A, p, 8, 0));

    /* repeated counter: the same frame again */
    TEST_ASSERT_EQUAL_INT64(RIG_E2E_ERR_REPEAT, rig_e2e_rx_accept(&rx, ID_A, p, 8, 100));
    TEST_ASSERT_EQUAL_INT64(1, rx.cnt.repeated);

    /* wrong DLC */
    frame(ID_A, p, &alive, 2);
    TEST_ASSERT_EQUAL_INT64(RIG_E2E_ERR_DLC, rig_e2e_rx_accept(&rx, ID_A, p, 7, 200));
    TEST_ASSERT_EQUAL_INT64(RIG_E2E_ERR_DLC, rig_e2e_rx_accept(&rx, ID_A, p, 0, 200));
    TEST_ASSERT_EQUAL_INT64(2, rx.cnt.wrong_dlc);

    /* bad CRC: one flipped payload bit, and a good payload under another ID */
    p[5] ^= 0x10u;
    TEST_ASSERT_EQUAL_INT64(RIG_E2E_ERR_CRC, rig_e2e_rx_accept(&rx, ID_A, p, 8, 300));
    p[5] ^= 0x10u;
    TEST_ASSERT_EQUAL_INT64(RIG_E2E_ERR_CRC, rig_e2e_rx_accept(&rx, ID_B, p, 8, 300));
    TEST_ASSERT_EQUAL_INT64(2, rx.cnt.bad_crc);

    /* unknown ID */
    TEST_ASSERT_EQUAL_INT64(RIG_E2E_ERR_UNKNOWN, rig_e2e_rx_accept(&rx, 0x7FF, p, 8, 300));
    TEST_ASSERT_EQUAL_INT64(1, rx.cnt.unknown_id);

    /* the untouched frame (counter +1 from the last accepted) is still fine */
    TEST_ASSERT_EQUAL_INT64(0, rig_e2e_rx_accept(&rx, ID_A, p, 8, 400));

    /* skipped counters: accepted, counted once, lost frames summed */
    frame(ID_A, p, &alive, 3);
    frame(ID_A, p, &alive, 4);
    frame(ID_A, p, &alive, 5); /* two frames never delivered */
    TEST_ASSERT_EQUAL_INT64(0, rig_e2e_rx_accept(&rx, ID_A, p, 8, 500));
    TEST_ASSERT_EQUAL_INT64(1, rx.cnt.skipped);
    TEST_ASSERT_EQUAL_INT64(2, rx.cnt.lost);

    TEST_ASSERT_EQUAL_INT64(3, rx.cnt.accepted);
    TEST_ASSERT_EQUAL_INT64(1 + 2 + 2 + 1 + 1, rig_e2e_error_total(&rx.cnt));
    TEST_ASSERT_EQUAL_INT64(3, rx.chan[0].accepted);
}

/* The age the stale decision judges: since the last accepted frame, none before the first,
 * and a rejected frame does not renew it. */
static void test_age_is_since_the_last_accepted_frame(void)
{
    rig_e2e_rx_t rx;
    TEST_ASSERT_EQUAL_INT64(0, rig_e2e_rx_init(&rx, SPEC, 2));
    uint32_t age = 12345u;
    TEST_ASSERT_FALSE(rig_e2e_rx_age_us(&rx, 0, 1000, &age));
    TEST_ASSERT_EQUAL_UINT32(12345u, age);
    uint8_t alive = 0u;
    uint8_t p[8];
    frame(ID_A, p, &alive, 0);
    TEST_ASSERT_EQUAL_INT64(0, rig_e2e_rx_accept(&rx, ID_A, p, 8, 1000));
    TEST_ASSERT_TRUE(rig_e2e_rx_age_us(&rx, 0, 5999, &age));
    TEST_ASSERT_EQUAL_UINT32(4999u, age);
    frame(ID_A, p, &alive, 0);
    p[0] ^= 0xFFu; /* bad CRC: rejected */
    TEST_ASSERT_NOT_EQUAL(0, rig_e2e_rx_accept(&rx, ID_A, p, 8, 5000));
    TEST_ASSERT_TRUE(rig_e2e_rx_age_us(&rx, 0, 6001, &age));
    TEST_ASSERT_EQUAL_UINT32(5001u, age); /* what rig_e2e_rx_poll finds stale at 6001 */
    TEST_ASSERT_EQUAL_INT64(2, rig_e2e_rx_poll(&rx, 6001));
}

static void test_stale_and_resync(void)
{
    rig_e2e_rx_t rx;
    TEST_ASSERT_EQUAL_INT64(0, rig_e2e_rx_init(&rx, SPEC, 2));
    /* never received: stale from the start, but not counted as a transition */
    TEST_ASSERT_EQUAL_INT64(2, rig_e2e_rx_poll(&rx, 0));
    TEST_ASSERT_EQUAL_INT64(0, rx.cnt.stale);
    uint8_t alive = 0u;
    uint8_t p[8];
    frame(ID_A, p, &alive, 0);
    TEST_ASSERT_EQUAL_INT64(0, rig_e2e_rx_accept(&rx, ID_A, p, 8, 1000));
    TEST_ASSERT_EQUAL_INT64(1, rig_e2e_rx_poll(&rx, 6000)); /* 5000 us later: not yet stale */
    TEST_ASSERT_TRUE(rig_e2e_rx_fresh(&rx, 0));
    TEST_ASSERT_EQUAL_INT64(2, rig_e2e_rx_poll(&rx, 6001));
    TEST_ASSERT_FALSE(rig_e2e_rx_fresh(&rx, 0));
    TEST_ASSERT_EQUAL_INT64(1, rx.cnt.stale);
    TEST_ASSERT_EQUAL_INT64(2, rig_e2e_rx_poll(&rx, 9000));
    TEST_ASSERT_EQUAL_INT64(1, rx.cnt.stale); /* counted once per episode */

    /* after stale, any counter value resynchronises without a skip count */
    alive = 7u;
    frame(ID_A, p, &alive, 0);
    TEST_ASSERT_EQUAL_INT64(0, rig_e2e_rx_accept(&rx, ID_A, p, 8, 9500));
    TEST_ASSERT_EQUAL_INT64(0, rx.cnt.skipped);
    TEST_ASSERT_TRUE(rig_e2e_rx_fresh(&rx, 0));

    /* stale detection across the 32-bit microsecond wrap */
    frame(ID_A, p, &alive, 0);
    TEST_ASSERT_EQUAL_INT64(0, rig_e2e_rx_accept(&rx, ID_A, p, 8, 0xFFFFF000u));
    TEST_ASSERT_EQUAL_INT64(1, rig_e2e_rx_poll(&rx, 0x00000100u));
    TEST_ASSERT_EQUAL_INT64(2, rig_e2e_rx_poll(&rx, 0x00000A00u));
    TEST_ASSERT_EQUAL_INT64(2, rx.cnt.stale);

    rig_e2e_rx_clear_counters(&rx);
    TEST_ASSERT_EQUAL_INT64(0, rx.cnt.stale);
}

static void test_counters_saturate(void)
{
    rig_e2e_rx_t rx;
    TEST_ASSERT_EQUAL_INT64(0, rig_e2e_rx_init(&rx, SPEC, 2));
    rx.cnt.unknown_id = UINT32_MAX - 1u;
    uint8_t p[8] = {0};
    (void)rig_e2e_rx_accept(&rx, 0x7FF, p, 8, 0);
    (void)rig_e2e_rx_accept(&rx, 0x7FF, p, 8, 0);
    TEST_ASSERT_EQUAL_INT64(UINT32_MAX, rx.cnt.unknown_id);
    TEST_ASSERT_EQUAL_INT64(UINT32_MAX, rig_e2e_error_total(&rx.cnt));
    TEST_ASSERT_EQUAL_INT64(255, rig_e2e_sat8(300u));
    TEST_ASSERT_EQUAL_INT64(65535, rig_e2e_sat16(70000u));
    TEST_ASSERT_EQUAL_INT64(RIG_E2E_ERR_ARG, rig_e2e_rx_accept(NULL, 0x7FF, p, 8, 0));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_crc8_check_value);
    RUN_TEST(test_crc8_table_matches_definition);
    RUN_TEST(test_frame_crc_covers_id_and_bytes_1_to_7);
    RUN_TEST(test_protect_writes_counter_and_wraps);
    RUN_TEST(test_init_rejects_bad_tables);
    RUN_TEST(test_accepts_good_sequence);
    RUN_TEST(test_rejects_and_counts_each_bad_kind);
    RUN_TEST(test_age_is_since_the_last_accepted_frame);
    RUN_TEST(test_stale_and_resync);
    RUN_TEST(test_counters_saturate);
    return UNITY_END();
}
