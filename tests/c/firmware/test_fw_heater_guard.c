/* Unit tests of firmware/core/heater_guard: a sound chamber gives no cause (heater steps,
 * common ambient error), a failed-open heater, a welded heater, a detached thermocouple, a
 * thermocouple fault and its restart. The chambers are the plant's first-order model (C 40 J/K,
 * G 5 W/K, 450 W, 0.3 s transport delay, 0.4 s thermocouple lag) integrated here at 1 ms. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>

#include "unity.h"

#include "heater_guard.h"

static const heater_guard_cfg_t CFG = {
    .model_C_J_K = 40.0f,
    .model_G_W_K = 5.0f,
    .heater_max_W = 450.0f,
    .ambient_degc = 25.0f,
    .delay_s = 0.3f,
    .tc_lag_s = 0.4f,
    .corr_1_s = 5.0f,
    .fail_K = 0.5f,
    .stuck_K = 0.25f,
    .xcheck_K = 2.0f,
    .hold_s = 0.02f,
    .settle_s = 2.0f,
};

#define LINE 300 /* 0.3 s at 1 ms */

typedef struct {
    float air, tc, ambient;
    float line[LINE];
    int pos;
    float forced; /* < 0: the heater follows its duty; else its fixed power fraction */
} chamber_t;

static void chamber_init_at(chamber_t *c, float t_degc, float ambient)
{
    *c = (chamber_t){.air = t_degc, .tc = t_degc, .ambient = ambient, .forced = -1.0f};
}

/* 10 ms at duty d */
static void chamber_10ms(chamber_t *c, float duty)
{
    const float d = c->forced >= 0.0f ? c->forced : duty;
    for (int k = 0; k < 10; ++k) {
        const float p = c->line[c->pos];
        c->line[c->pos] = d * 450.0f;
        c->pos = (c->pos + 1) % LINE;
        c->air += 1.0e-3f * (p - 5.0f * (c->air - c->ambient)) / 40.0f;
        c->tc += 1.0e-3f * (c->air - c->tc) / 0.4f;
    }
}

typedef struct {
    chamber_t ch[2];
    heater_guard_t g;
    float duty[2];
    float tc_offset[2]; /* what the thermocouple adds to its reading */
} rig_t;

static void rig_init(rig_t *r, float t_degc, float ambient)
{
    *r = (rig_t){0};
    chamber_init_at(&r->ch[0], t_degc, ambient);
    chamber_init_at(&r->ch[1], t_degc, ambient);
    heater_guard_init(&r->g);
}

/* one thermocouple period: the duties run 10 ms, then the guard sees the sample */
static uint32_t rig_step(rig_t *r, bool valid_a)
{
    heater_guard_in_t in;
    for (int i = 0; i < 2; ++i) {
        chamber_10ms(&r->ch[i], r->duty[i]);
        in.meas_degc[i] = r->ch[i].tc + r->tc_offset[i];
        in.valid[i] = i == 0 ? valid_a : true;
        in.power_W[i] = r->duty[i] * 450.0f;
    }
    return heater_guard_step(&r->g, &CFG, &in, 0.01f);
}

/* a P loop on the (possibly wrong) reading, as the chamber loop would hold a set-point */
static void hold(rig_t *r, const float set[2])
{
    for (int i = 0; i < 2; ++i) {
        const float meas = r->ch[i].tc + r->tc_offset[i];
        const float p = 5.0f * (set[i] - 25.0f) + 60.0f * (set[i] - meas);
        r->duty[i] = p < 0.0f ? 0.0f : (p > 450.0f ? 1.0f : p / 450.0f);
    }
}

void setUp(void) {}
void tearDown(void) {}

static void test_sound_chambers_give_no_cause(void)
{
    rig_t r;
    rig_init(&r, 25.0f, 25.0f);
    float worst = 0.0f;
    for (int k = 0; k < 6000; ++k) { /* 60 s of duty steps 0 -> 100 % -> 20 % -> 0 */
        const int s = k / 1500;
        r.duty[0] = s == 0 ? 0.0f : (s == 1 ? 1.0f : (s == 2 ? 0.2f : 0.0f));
        r.duty[1] = 1.0f - r.duty[0];
        TEST_ASSERT_EQUAL_UINT32(0u, rig_step(&r, true));
        for (int i = 0; i < 2; ++i) {
            worst = fmaxf(worst, fabsf(r.g.ch[i].resid_K));
        }
    }
    TEST_ASSERT_FLOAT_WITHIN(0.1f, 0.0f, worst); /* the model is the chamber: discretisation only */
}

static void test_a_common_ambient_error_gives_no_cause(void)
{
    rig_t r;
    rig_init(&r, 28.0f, 28.0f); /* the lab is 3 K warmer than calibrated */
    const float set[2] = {70.0f, 40.0f};
    for (int k = 0; k < 12000; ++k) {
        hold(&r, set);
        TEST_ASSERT_EQUAL_UINT32(0u, rig_step(&r, true));
    }
    /* r0 follows the ambient error fully, and the same way in both chambers */
    TEST_ASSERT_FLOAT_WITHIN(0.3f, -3.0f, r.g.ch[0].resid0_K);
    TEST_ASSERT_FLOAT_WITHIN(0.05f, 0.0f, r.g.ch[0].resid0_K - r.g.ch[1].resid0_K);
    TEST_ASSERT_TRUE(fabsf(r.g.ch[0].resid_K) < 0.15f); /* 3 K x 0.125 / 5.125 */
}

/* run until a cause appears; returns its time after the fault [s] or -1 */
static float until(rig_t *r, const float set[2], uint32_t cause, float max_s, uint32_t *seen)
{
    for (int k = 0; k < (int)(max_s * 100.0f); ++k) {
        hold(r, set);
        const uint32_t c = rig_step(r, true);
        if (c != 0u) {
            *seen = c;
            return (c & cause) ? (float)(k + 1) * 0.01f : -1.0f;
        }
    }
    *seen = 0u;
    return -1.0f;
}

static void test_failed_open_heater_is_ineffective(void)
{
    rig_t r;
    rig_init(&r, 25.0f, 25.0f);
    const float set[2] = {70.0f, 70.0f};
    for (int k = 0; k < 6000; ++k) {
        hold(&r, set);
        TEST_ASSERT_EQUAL_UINT32(0u, rig_step(&r, true));
    }
    r.ch[1].forced = 0.0f; /* heater B gives nothing */
    uint32_t seen;
    const float t = until(&r, set, HEATER_GUARD_C_FAIL_B, 5.0f, &seen);
    TEST_ASSERT_TRUE_MESSAGE(t > 0.0f, "HEATER_B");
    TEST_ASSERT_TRUE(t < 1.0f); /* 0.3 s delay + the thermocouple showing 0.5 K */
    TEST_ASSERT_EQUAL_UINT32(0u, seen & (HEATER_GUARD_C_FAIL_A | HEATER_GUARD_C_STUCK_A));
}

static void test_welded_heater_is_stuck_before_the_air_is_5_K_over(void)
{
    rig_t r;
    rig_init(&r, 25.0f, 25.0f);
    const float set[2] = {30.0f, 30.0f};
    for (int k = 0; k < 6000; ++k) {
        hold(&r, set);
        TEST_ASSERT_EQUAL_UINT32(0u, rig_step(&r, true));
    }
    r.ch[0].forced = 1.0f; /* heater A welded on */
    uint32_t seen;
    const float t = until(&r, set, HEATER_GUARD_C_STUCK_A, 5.0f, &seen);
    TEST_ASSERT_TRUE_MESSAGE(t > 0.0f, "HEATER_STUCK_A");
    /* the power enable cuts the heater now; what is in the transport delay still arrives */
    r.ch[0].forced = 0.0f;
    float peak = r.ch[0].air;
    for (int k = 0; k < 100; ++k) {
        chamber_10ms(&r.ch[0], 0.0f);
        peak = fmaxf(peak, r.ch[0].air);
    }
    TEST_ASSERT_TRUE(t < 0.5f);
    TEST_ASSERT_TRUE(peak < 30.0f + 5.0f);
}

static void test_detached_thermocouple_fails_the_cross_check(void)
{
    rig_t r;
    rig_init(&r, 25.0f, 25.0f);
    const float set[2] = {50.0f, 50.0f};
    for (int k = 0; k < 6000; ++k) {
        hold(&r, set);
        TEST_ASSERT_EQUAL_UINT32(0u, rig_step(&r, true));
    }
    /* thermocouple A slowly leaves its chamber: it reads toward the ambient at 0.1 K/s, too
     * slowly for the judged model, and the loop heats the air to keep the reading */
    uint32_t seen = 0u;
    float air_at = 0.0f;
    int k = 0;
    for (; k < 20000 && seen == 0u; ++k) {
        r.tc_offset[0] -= 0.001f;
        hold(&r, set);
        seen = rig_step(&r, true);
        air_at = r.ch[0].air;
    }
    TEST_ASSERT_TRUE(seen & (HEATER_GUARD_C_XCHECK | HEATER_GUARD_C_FAIL_A));
    TEST_ASSERT_TRUE(air_at < 50.0f + 5.0f);
    TEST_ASSERT_EQUAL_UINT32(0u, seen & (HEATER_GUARD_C_FAIL_B | HEATER_GUARD_C_STUCK_B));
}

static void test_invalid_thermocouple_is_not_judged_and_restarts(void)
{
    rig_t r;
    rig_init(&r, 25.0f, 25.0f);
    r.duty[0] = 0.5f;
    for (int k = 0; k < 500; ++k) {
        TEST_ASSERT_EQUAL_UINT32(0u, rig_step(&r, false)); /* A has no valid reading */
    }
    TEST_ASSERT_FALSE(r.g.ch[0].running);
    /* back: the models restart at the reading (the air is 20 K warm), settle, no cause */
    for (int k = 0; k < 3000; ++k) {
        TEST_ASSERT_EQUAL_UINT32(0u, rig_step(&r, true));
    }
    TEST_ASSERT_TRUE(r.g.ch[0].running);
    /* during the settling time a 3 K jump of the reading is not judged, after it it is */
    rig_init(&r, 25.0f, 25.0f);
    (void)rig_step(&r, true);
    r.tc_offset[0] = 3.0f;
    for (int k = 0; k < 150; ++k) {
        TEST_ASSERT_EQUAL_UINT32(0u, rig_step(&r, true) & HEATER_GUARD_C_STUCK_A);
    }
    r.tc_offset[0] = 0.0f;
    for (int k = 0; k < 300; ++k) {
        (void)rig_step(&r, true);
    }
    r.tc_offset[0] = 3.0f;
    TEST_ASSERT_TRUE(rig_step(&r, true) == 0u); /* the hold: one sample is not enough */
    TEST_ASSERT_TRUE(rig_step(&r, true) & HEATER_GUARD_C_STUCK_A);
}

static void test_cfg_check(void)
{
    TEST_ASSERT_EQUAL_INT(0, heater_guard_cfg_check(&CFG));
    heater_guard_cfg_t c = CFG;
    c.fail_K = 0.0f;
    TEST_ASSERT_EQUAL_INT(-RIG_EINVAL, heater_guard_cfg_check(&c));
    c = CFG;
    c.tc_lag_s = NAN;
    TEST_ASSERT_EQUAL_INT(-RIG_EINVAL, heater_guard_cfg_check(&c));
    c = CFG;
    c.delay_s = -0.1f;
    TEST_ASSERT_EQUAL_INT(-RIG_EINVAL, heater_guard_cfg_check(&c));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_sound_chambers_give_no_cause);
    RUN_TEST(test_a_common_ambient_error_gives_no_cause);
    RUN_TEST(test_failed_open_heater_is_ineffective);
    RUN_TEST(test_welded_heater_is_stuck_before_the_air_is_5_K_over);
    RUN_TEST(test_detached_thermocouple_fails_the_cross_check);
    RUN_TEST(test_invalid_thermocouple_is_not_judged_and_restarts);
    RUN_TEST(test_cfg_check);
    return UNITY_END();
}
