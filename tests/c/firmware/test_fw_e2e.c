/* Unit tests of firmware/protocol/rig_e2e: CRC-8, protect, every kind of bad frame. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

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

static void test_crc8_check_value(void **state)
{
    (void)state;
    const uint8_t check[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
    assert_int_equal(rig_e2e_crc8(check, sizeof check), 0x4B);
    const uint8_t zeros[4] = {0};
    assert_int_equal(rig_e2e_crc8(zeros, sizeof zeros), 0x59);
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

static void test_crc8_table_matches_definition(void **state)
{
    (void)state;
    uint8_t buf[3];
    for (unsigned a = 0; a < 256u; ++a) {
        buf[0] = (uint8_t)a;
        buf[1] = (uint8_t)(a * 7u + 3u);
        buf[2] = (uint8_t)~a;
        assert_int_equal(rig_e2e_crc8(buf, 1), crc8_bitwise(buf, 1));
        assert_int_equal(rig_e2e_crc8(buf, 3), crc8_bitwise(buf, 3));
    }
}

static void test_frame_crc_covers_id_and_bytes_1_to_7(void **state)
{
    (void)state;
    uint8_t p[8] = {0, 1, 2, 3, 4, 5, 6, 7};
    const uint8_t ref[9] = {(uint8_t)(ID_A & 0xFF), (uint8_t)(ID_A >> 8), 1, 2, 3, 4, 5, 6, 7};
    assert_int_equal(rig_e2e_frame_crc(ID_A, p), rig_e2e_crc8(ref, sizeof ref));
    const uint8_t c = rig_e2e_frame_crc(ID_A, p);
    p[0] = 0x55; /* byte 0 is the CRC itself: not covered */
    assert_int_equal(rig_e2e_frame_crc(ID_A, p), c);
    assert_int_not_equal(rig_e2e_frame_crc(ID_A + 1u, p), c);
    for (unsigned i = 1; i < 8u; ++i) {
        p[i] ^= 0x01u;
        assert_int_not_equal(rig_e2e_frame_crc(ID_A, p), c);
        p[i] ^= 0x01u;
    }
}

static void test_protect_writes_counter_and_wraps(void **state)
{
    (void)state;
    uint8_t alive = 14u;
    uint8_t p[8];
    frame(ID_A, p, &alive, 0);
    assert_int_equal(p[1], 0xAE);
    assert_int_equal(alive, 15);
    frame(ID_A, p, &alive, 0);
    assert_int_equal(rig_e2e_alive(p), 15);
    assert_int_equal(alive, 0);
    assert_int_equal(p[0], rig_e2e_frame_crc(ID_A, p));
}

static void test_init_rejects_bad_tables(void **state)
{
    (void)state;
    rig_e2e_rx_t rx;
    const rig_e2e_rx_spec_t dup[] = {{0x100, 0}, {0x100, 0}};
    const rig_e2e_rx_spec_t ext[] = {{0x800, 0}};
    assert_int_equal(rig_e2e_rx_init(&rx, dup, 2), RIG_E2E_ERR_ARG);
    assert_int_equal(rig_e2e_rx_init(&rx, ext, 1), RIG_E2E_ERR_ARG);
    assert_int_equal(rig_e2e_rx_init(&rx, SPEC, 0), RIG_E2E_ERR_ARG);
    assert_int_equal(rig_e2e_rx_init(&rx, SPEC, RIG_E2E_MAX_RX + 1u), RIG_E2E_ERR_ARG);
    assert_int_equal(rig_e2e_rx_init(&rx, SPEC, 2), 0);
    assert_false(rig_e2e_rx_fresh(&rx, 0));
    assert_int_equal(rig_e2e_rx_find(&rx, ID_B), 1);
    assert_int_equal(rig_e2e_rx_find(&rx, 0x7FF), -1);
}

static void test_accepts_good_sequence(void **state)
{
    (void)state;
    rig_e2e_rx_t rx;
    assert_int_equal(rig_e2e_rx_init(&rx, SPEC, 2), 0);
    uint8_t alive = 9u; /* any start value: first frame resynchronises */
    uint8_t p[8];
    for (uint32_t t = 0; t < 40u; ++t) {
        frame(ID_A, p, &alive, (uint8_t)t);
        assert_int_equal(rig_e2e_rx_accept(&rx, ID_A, p, 8, t * 1000u), 0);
    }
    assert_true(rig_e2e_rx_fresh(&rx, 0));
    assert_int_equal(rx.cnt.accepted, 40);
    assert_int_equal(rig_e2e_error_total(&rx.cnt), 0);
}

static void test_rejects_and_counts_each_bad_kind(void **state)
{
    (void)state;
    rig_e2e_rx_t rx;
    assert_int_equal(rig_e2e_rx_init(&rx, SPEC, 2), 0);
    uint8_t alive = 0u;
    uint8_t p[8];
    frame(ID_A, p, &alive, 1);
    assert_int_equal(rig_e2e_rx_accept(&rx, ID_A, p, 8, 0), 0);

    /* repeated counter: the same frame again */
    assert_int_equal(rig_e2e_rx_accept(&rx, ID_A, p, 8, 100), RIG_E2E_ERR_REPEAT);
    assert_int_equal(rx.cnt.repeated, 1);

    /* wrong DLC */
    frame(ID_A, p, &alive, 2);
    assert_int_equal(rig_e2e_rx_accept(&rx, ID_A, p, 7, 200), RIG_E2E_ERR_DLC);
    assert_int_equal(rig_e2e_rx_accept(&rx, ID_A, p, 0, 200), RIG_E2E_ERR_DLC);
    assert_int_equal(rx.cnt.wrong_dlc, 2);

    /* bad CRC: one flipped payload bit, and a good payload under another ID */
    p[5] ^= 0x10u;
    assert_int_equal(rig_e2e_rx_accept(&rx, ID_A, p, 8, 300), RIG_E2E_ERR_CRC);
    p[5] ^= 0x10u;
    assert_int_equal(rig_e2e_rx_accept(&rx, ID_B, p, 8, 300), RIG_E2E_ERR_CRC);
    assert_int_equal(rx.cnt.bad_crc, 2);

    /* unknown ID */
    assert_int_equal(rig_e2e_rx_accept(&rx, 0x7FF, p, 8, 300), RIG_E2E_ERR_UNKNOWN);
    assert_int_equal(rx.cnt.unknown_id, 1);

    /* the untouched frame (counter +1 from the last accepted) is still fine */
    assert_int_equal(rig_e2e_rx_accept(&rx, ID_A, p, 8, 400), 0);

    /* skipped counters: accepted, counted once, lost frames summed */
    frame(ID_A, p, &alive, 3);
    frame(ID_A, p, &alive, 4);
    frame(ID_A, p, &alive, 5); /* two frames never delivered */
    assert_int_equal(rig_e2e_rx_accept(&rx, ID_A, p, 8, 500), 0);
    assert_int_equal(rx.cnt.skipped, 1);
    assert_int_equal(rx.cnt.lost, 2);

    assert_int_equal(rx.cnt.accepted, 3);
    assert_int_equal(rig_e2e_error_total(&rx.cnt), 1 + 2 + 2 + 1 + 1);
    assert_int_equal(rx.chan[0].accepted, 3);
}

static void test_stale_and_resync(void **state)
{
    (void)state;
    rig_e2e_rx_t rx;
    assert_int_equal(rig_e2e_rx_init(&rx, SPEC, 2), 0);
    /* never received: stale from the start, but not counted as a transition */
    assert_int_equal(rig_e2e_rx_poll(&rx, 0), 2);
    assert_int_equal(rx.cnt.stale, 0);
    uint8_t alive = 0u;
    uint8_t p[8];
    frame(ID_A, p, &alive, 0);
    assert_int_equal(rig_e2e_rx_accept(&rx, ID_A, p, 8, 1000), 0);
    assert_int_equal(rig_e2e_rx_poll(&rx, 6000), 1); /* 5000 us later: not yet stale */
    assert_true(rig_e2e_rx_fresh(&rx, 0));
    assert_int_equal(rig_e2e_rx_poll(&rx, 6001), 2);
    assert_false(rig_e2e_rx_fresh(&rx, 0));
    assert_int_equal(rx.cnt.stale, 1);
    assert_int_equal(rig_e2e_rx_poll(&rx, 9000), 2);
    assert_int_equal(rx.cnt.stale, 1); /* counted once per episode */

    /* after stale, any counter value resynchronises without a skip count */
    alive = 7u;
    frame(ID_A, p, &alive, 0);
    assert_int_equal(rig_e2e_rx_accept(&rx, ID_A, p, 8, 9500), 0);
    assert_int_equal(rx.cnt.skipped, 0);
    assert_true(rig_e2e_rx_fresh(&rx, 0));

    /* stale detection across the 32-bit microsecond wrap */
    frame(ID_A, p, &alive, 0);
    assert_int_equal(rig_e2e_rx_accept(&rx, ID_A, p, 8, 0xFFFFF000u), 0);
    assert_int_equal(rig_e2e_rx_poll(&rx, 0x00000100u), 1);
    assert_int_equal(rig_e2e_rx_poll(&rx, 0x00000A00u), 2);
    assert_int_equal(rx.cnt.stale, 2);

    rig_e2e_rx_clear_counters(&rx);
    assert_int_equal(rx.cnt.stale, 0);
}

static void test_counters_saturate(void **state)
{
    (void)state;
    rig_e2e_rx_t rx;
    assert_int_equal(rig_e2e_rx_init(&rx, SPEC, 2), 0);
    rx.cnt.unknown_id = UINT32_MAX - 1u;
    uint8_t p[8] = {0};
    (void)rig_e2e_rx_accept(&rx, 0x7FF, p, 8, 0);
    (void)rig_e2e_rx_accept(&rx, 0x7FF, p, 8, 0);
    assert_int_equal(rx.cnt.unknown_id, UINT32_MAX);
    assert_int_equal(rig_e2e_error_total(&rx.cnt), UINT32_MAX);
    assert_int_equal(rig_e2e_sat8(300u), 255);
    assert_int_equal(rig_e2e_sat16(70000u), 65535);
    assert_int_equal(rig_e2e_rx_accept(NULL, 0x7FF, p, 8, 0), RIG_E2E_ERR_ARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_crc8_check_value),
        cmocka_unit_test(test_crc8_table_matches_definition),
        cmocka_unit_test(test_frame_crc_covers_id_and_bytes_1_to_7),
        cmocka_unit_test(test_protect_writes_counter_and_wraps),
        cmocka_unit_test(test_init_rejects_bad_tables),
        cmocka_unit_test(test_accepts_good_sequence),
        cmocka_unit_test(test_rejects_and_counts_each_bad_kind),
        cmocka_unit_test(test_stale_and_resync),
        cmocka_unit_test(test_counters_saturate),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
