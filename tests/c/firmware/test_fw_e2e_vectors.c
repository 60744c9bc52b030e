/* The committed E2E test vectors (firmware/e2e_vectors.csv, scheme in firmware/E2E.md) against
 * the firmware's implementation: rig_e2e_protect produces each vector's output payload and
 * next counter, rig_e2e_frame_crc its CRC, and the CRC-8 parameters give the catalogue check
 * value and residue. The same file is checked in Python against rig_host.protocol. */
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "unity.h"

#include "e2e_vectors.h"
#include "rig_e2e.h"

#define N_VECTORS (sizeof E2E_VECTORS / sizeof E2E_VECTORS[0])

static void test_crc8_parameters(void)
{
    const uint8_t check[9] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
    TEST_ASSERT_EQUAL_HEX8(0x4B, rig_e2e_crc8(check, sizeof check));
    const uint8_t zeros[4] = {0};
    TEST_ASSERT_EQUAL_HEX8(0x59, rig_e2e_crc8(zeros, sizeof zeros));
    TEST_ASSERT_EQUAL_HEX8(0x00, rig_e2e_crc8(check, 0)); /* init 0xFF ^ final XOR 0xFF */
    /* residue: the CRC register after a message followed by its CRC (before the final XOR) */
    uint8_t with_crc[10];
    memcpy(with_crc, check, sizeof check);
    with_crc[9] = 0x4Bu;
    TEST_ASSERT_EQUAL_HEX8(0xC4, rig_e2e_crc8(with_crc, sizeof with_crc) ^ 0xFFu);
}

static void test_sender_vectors(void)
{
    TEST_ASSERT_TRUE(N_VECTORS >= 40u);
    for (size_t i = 0; i < N_VECTORS; ++i) {
        const e2e_vector_t *v = &E2E_VECTORS[i];
        uint8_t payload[8];
        memcpy(payload, v->input, sizeof payload);
        uint8_t alive = v->alive;
        rig_e2e_protect(v->can_id, payload, &alive);
        TEST_ASSERT_EQUAL_HEX8_ARRAY_MESSAGE(v->output, payload, 8, v->name);
        TEST_ASSERT_EQUAL_INT64_MESSAGE(v->next_alive, alive, v->name);
        TEST_ASSERT_EQUAL_HEX8_MESSAGE(v->crc, rig_e2e_frame_crc(v->can_id, v->output), v->name);
        TEST_ASSERT_EQUAL_INT64_MESSAGE(v->alive, rig_e2e_alive(v->output), v->name);
    }
}

/* Every counter value 0..15 is sent (the range is 0..15, not AUTOSAR Profile 01's 0..14). */
static void test_counter_range_is_0_to_15(void)
{
    bool seen[16] = {false};
    for (size_t i = 0; i < N_VECTORS; ++i) {
        seen[E2E_VECTORS[i].alive] = true;
    }
    for (int a = 0; a < 16; ++a) {
        TEST_ASSERT_TRUE(seen[a]);
    }
    uint8_t payload[8] = {0};
    uint8_t alive = 15u;
    rig_e2e_protect(0x200u, payload, &alive);
    TEST_ASSERT_EQUAL_INT64(15, rig_e2e_alive(payload));
    TEST_ASSERT_EQUAL_INT64(0, alive);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_crc8_parameters);
    RUN_TEST(test_sender_vectors);
    RUN_TEST(test_counter_range_is_0_to_15);
    return UNITY_END();
}
