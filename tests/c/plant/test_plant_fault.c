/* Fault injection (hil_plant/fault.h): spec syntax, time patterns, each kind's effect on the
 * sensors and the physics, records, determinism. */
#include <stddef.h>
#include <stdint.h>

#include "unity.h"
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "hil_plant/plant.h"

static plant_params_t P;
static plant_t A, B;

static void init_sma(plant_t *pl, uint64_t seed)
{
    TEST_ASSERT_EQUAL_INT64(0, plant_params_builtin(&P, "sma"));
    plant_init(pl, &P, 30.0, seed);
    TEST_ASSERT_EQUAL_INT64(0, pl->error);
}

static int inject(plant_t *pl, const char *spec)
{
    plant_fault_t f;
    char err[PLANT_ERR_MSG_SIZE];
    TEST_ASSERT_EQUAL_INT64(0, plant_fault_parse(spec, &f, err, sizeof err));
    const int id = plant_fault_inject(pl, &f, err, sizeof err);
    TEST_ASSERT_TRUE(id >= 0);
    return id;
}

static void run(plant_t *pl, const plant_actuators_t *u, plant_sensors_t *y, int ms)
{
    for (int i = 0; i < ms; i++) {
        TEST_ASSERT_EQUAL_INT64(0, plant_step_1ms(pl, u, y));
    }
}

/* every kind parses from its defaults, formats, and parses back to the same fault */
static void test_spec_round_trip(void)
{
    for (int k = 1; k < PLANT_FAULT_N_KINDS; k++) {
        const char *name = plant_fault_kind_name(k);
        TEST_ASSERT_NOT_NULL(name);
        TEST_ASSERT_EQUAL_INT64(k, plant_fault_kind_from_name(name));
        char spec[PLANT_FAULT_SPEC_SIZE];
        snprintf(spec, sizeof spec, "%s,start_s=1.5,duration_s=2,period_s=0.2,duty=0.25", name);
        if (k == PLANT_FAULT_TC_DETACHED || k == PLANT_FAULT_TC_STUCK ||
            k == PLANT_FAULT_TC_OFFSET || k == PLANT_FAULT_TC_OPEN) {
            strcat(spec, ",chamber=b");
        }
        plant_fault_t f, g;
        char err[PLANT_ERR_MSG_SIZE] = "";
        TEST_ASSERT_EQUAL_INT64(0, plant_fault_parse(spec, &f, err, sizeof err));
        char text[PLANT_FAULT_SPEC_SIZE];
        TEST_ASSERT_TRUE(plant_fault_format(&f, text, sizeof text) > 0);
        TEST_ASSERT_EQUAL_INT64(0, plant_fault_parse(text, &g, err, sizeof err));
        TEST_ASSERT_EQUAL_MEMORY(&g, &f, sizeof f);
        TEST_ASSERT_TRUE(f.start_s == 1.5 && f.duration_s == 2.0 && f.duty == 0.25);
    }
    TEST_ASSERT_NULL(plant_fault_kind_name(0));
    TEST_ASSERT_NULL(plant_fault_kind_name(PLANT_FAULT_N_KINDS));
}

static void test_spec_errors(void)
{
    plant_fault_t f;
    char err[PLANT_ERR_MSG_SIZE];
    TEST_ASSERT_EQUAL_INT64(PLANT_ENOENT, plant_fault_parse("encoder_melted", &f, err, sizeof err));
    TEST_ASSERT_NOT_NULL(strstr(err, "encoder_melted"));
    TEST_ASSERT_EQUAL_INT64(PLANT_ENOENT,
                            plant_fault_parse("encoder_lost,colour=3", &f, err, sizeof err));
    TEST_ASSERT_EQUAL_INT64(PLANT_EINVAL,
                            plant_fault_parse("encoder_lost,fraction=2", &f, err, sizeof err));
    TEST_ASSERT_NOT_NULL(strstr(err, "fraction"));
    TEST_ASSERT_EQUAL_INT64(PLANT_EINVAL,
                            plant_fault_parse("encoder_lost,fraction=nan", &f, err, sizeof err));
    TEST_ASSERT_EQUAL_INT64(PLANT_EINVAL,
                            plant_fault_parse("tc_open,chamber=c", &f, err, sizeof err));
    TEST_ASSERT_EQUAL_INT64(PLANT_EINVAL,
                            plant_fault_parse("spring_broken,index=7", &f, err, sizeof err));
    TEST_ASSERT_EQUAL_INT64(PLANT_EINVAL,
                            plant_fault_parse("motor_open,start_s=-1", &f, err, sizeof err));
    TEST_ASSERT_EQUAL_INT64(PLANT_EINVAL,
                            plant_fault_parse("motor_open,period_s=1,duty=0", &f, err, sizeof err));
    TEST_ASSERT_EQUAL_INT64(PLANT_EINVAL,
                            plant_fault_parse("motor_open,start_s", &f, err, sizeof err));
    TEST_ASSERT_EQUAL_INT64(PLANT_EINVAL, plant_fault_parse(NULL, &f, err, sizeof err));
    /* rub must reduce the clearance */
    init_sma(&A, 1);
    TEST_ASSERT_EQUAL_INT64(0, plant_fault_parse("rub,clearance_m=0.009", &f, err, sizeof err));
    TEST_ASSERT_EQUAL_INT64(PLANT_EINVAL, plant_fault_inject(&A, &f, err, sizeof err));
    /* slots run out */
    TEST_ASSERT_EQUAL_INT64(0, plant_fault_parse("motor_open,start_s=100", &f, err, sizeof err));
    for (int i = 0; i < PLANT_MAX_FAULTS; i++) {
        TEST_ASSERT_EQUAL_INT64(i, plant_fault_inject(&A, &f, err, sizeof err));
    }
    TEST_ASSERT_EQUAL_INT64(PLANT_ENOENT, plant_fault_inject(&A, &f, err, sizeof err));
    TEST_ASSERT_EQUAL_INT64(0, plant_fault_clear(&A, -1));
    TEST_ASSERT_EQUAL_INT64(0, plant_fault_inject(&A, &f, err, sizeof err));
}

/* before its onset a fault changes nothing: the same bits as a plant without faults */
static void test_no_effect_before_onset(void)
{
    init_sma(&A, 7);
    init_sma(&B, 7);
    inject(&B, "probe_noise,sigma_m=1e-4,start_s=0.5");
    inject(&B, "imbalance,start_s=0.5");
    const plant_actuators_t u = {.motor_voltage_V = 6.0, .heater_duty_a = 0.5};
    plant_sensors_t ya, yb;
    for (int i = 0; i < 500; i++) {
        TEST_ASSERT_EQUAL_INT64(0, plant_step_1ms(&A, &u, &ya));
        TEST_ASSERT_EQUAL_INT64(0, plant_step_1ms(&B, &u, &yb));
    }
    TEST_ASSERT_EQUAL_MEMORY(B.x, A.x, sizeof A.x);
    TEST_ASSERT_EQUAL_MEMORY(&yb, &ya, sizeof ya);
    TEST_ASSERT_TRUE(B.truth.fault_active == 0);
    run(&A, &u, &ya, 1);
    run(&B, &u, &yb, 1);
    TEST_ASSERT_TRUE(B.truth.fault_active ==
                     ((1ull << PLANT_FAULT_PROBE_NOISE) | (1ull << PLANT_FAULT_IMBALANCE)));
    TEST_ASSERT_TRUE(ya.probe_x_m != yb.probe_x_m);
}

/* stuck: frozen count, the counts missed stay missed; sign: runs backwards; jump: + counts */
static void test_encoder(void)
{
    init_sma(&A, 1);
    plant_prescribe_speed(&A, 2.0 * PLANT_PI * 5.0, 0.0); /* 5 Hz = 10 counts/ms */
    plant_sensors_t y;
    run(&A, NULL, &y, 100);
    inject(&A, "encoder_stuck,start_s=0.1,duration_s=0.05");
    const uint32_t before = y.encoder_count;
    run(&A, NULL, &y, 50);
    TEST_ASSERT_EQUAL_INT64(before, y.encoder_count);
    run(&A, NULL, &y, 10);
    const double true_cnt = floor(A.truth.theta_rad / (2.0 * PLANT_PI) * P.encoder_counts_rev);
    const int64_t lost = (int64_t)true_cnt - (int64_t)y.encoder_count;
    TEST_ASSERT_TRUE(lost >= 495 && lost <= 505); /* 50 ms x 10 counts/ms */
    const uint32_t c0 = y.encoder_count;
    inject(&A, "encoder_sign");
    run(&A, NULL, &y, 10);
    TEST_ASSERT_TRUE((int32_t)(y.encoder_count - c0) <= -95);
    plant_fault_clear(&A, -1);
    const uint32_t c1 = y.encoder_count;
    inject(&A, "encoder_jump,counts=1000");
    run(&A, NULL, &y, 1);
    TEST_ASSERT_TRUE((int32_t)(y.encoder_count - c1) >= 1009 &&
                     (int32_t)(y.encoder_count - c1) <= 1011);
    plant_fault_clear(&A, -1);
    const uint32_t c2 = y.encoder_count;
    inject(&A, "encoder_lost,fraction=0.25");
    run(&A, NULL, &y, 100);
    const int32_t got = (int32_t)(y.encoder_count - c2);
    TEST_ASSERT_TRUE(got >= 745 && got <= 755);
}

/* intermittent: active duty * period of each period, records with their times */
static void test_intermittent_and_records(void)
{
    init_sma(&A, 1);
    inject(&A, "heater_open,chamber=a,start_s=0.010,duration_s=0.1,period_s=0.02,duty=0.25");
    int active = 0;
    for (int i = 0; i < 200; i++) {
        TEST_ASSERT_EQUAL_INT64(0, plant_step_1ms(&A, NULL, NULL));
        active += (A.truth.fault_active & (1ull << PLANT_FAULT_HEATER_OPEN)) != 0;
    }
    TEST_ASSERT_EQUAL_INT64(25, active); /* 5 periods x 5 ms */
    plant_fault_event_t ev[PLANT_FAULT_EVENT_QUEUE];
    const size_t n = plant_fault_events(&A, ev, PLANT_FAULT_EVENT_QUEUE);
    TEST_ASSERT_EQUAL_INT64(10, n);
    TEST_ASSERT_TRUE(ev[0].onset && fabs(ev[0].t_s - 0.010) < 1e-12);
    TEST_ASSERT_TRUE(!ev[1].onset && fabs(ev[1].t_s - 0.015) < 1e-12);
    TEST_ASSERT_TRUE(ev[8].onset && fabs(ev[8].t_s - 0.090) < 1e-12);
    TEST_ASSERT_EQUAL_INT64(PLANT_FAULT_HEATER_OPEN, ev[0].kind);
    TEST_ASSERT_EQUAL_INT64(0, plant_fault_events(&A, ev, PLANT_FAULT_EVENT_QUEUE));
    /* the window is over: the slot is free */
    TEST_ASSERT_EQUAL_INT64(0, A.n_faults_used);
}

static void test_heaters(void)
{
    init_sma(&A, 1);
    inject(&A, "heater_welded,chamber=a");
    inject(&A, "heater_open,chamber=b");
    const plant_actuators_t u = {.heater_duty_a = 0.0, .heater_duty_b = 1.0};
    run(&A, &u, NULL, (int)(P.heater_delay_s * 1000.0) + 2);
    TEST_ASSERT_TRUE(A.truth.heater_power_W[0] == P.heater_max_W);
    TEST_ASSERT_TRUE(A.truth.heater_power_W[1] == 0.0);
}

static void test_thermocouples(void)
{
    init_sma(&A, 1);
    plant_prescribe_air(&A, PLANT_CHAMBER_A, 70.0);
    plant_prescribe_air(&A, PLANT_CHAMBER_B, 70.0);
    plant_sensors_t y;
    run(&A, NULL, &y, 20000); /* thermocouples settle on the 70 degC air */
    TEST_ASSERT_TRUE(fabs(y.tc_a_degc - 70.0) < 0.5);
    inject(&A, "tc_detached,chamber=a,ambient_weight=1,tau_s=5");
    inject(&A, "tc_open,chamber=b");
    run(&A, NULL, &y, 5000);
    const double expect = P.ambient_degc + (70.0 - P.ambient_degc) * exp(-1.0);
    TEST_ASSERT_TRUE(fabs(y.tc_a_degc - expect) < 0.5);
    TEST_ASSERT_TRUE(isnan(y.tc_b_degc));
    plant_fault_clear(&A, -1);
    inject(&A, "tc_offset,chamber=a,offset_degc=-5,drift_degc_s=1");
    run(&A, NULL, &y, 2000);
    TEST_ASSERT_TRUE(fabs(y.tc_a_degc - (70.0 - 5.0 + 2.0)) < 0.5);
    plant_fault_clear(&A, -1);
    run(&A, NULL, &y, 1);
    const double held = y.tc_a_degc;
    inject(&A, "tc_stuck,chamber=a");
    plant_prescribe_air(&A, PLANT_CHAMBER_A, 40.0);
    run(&A, NULL, &y, 3000);
    TEST_ASSERT_TRUE(y.tc_a_degc == held);
}

static void test_probes_and_accels(void)
{
    init_sma(&A, 1);
    plant_sensors_t y;
    run(&A, NULL, &y, 5);
    const double px = y.probe_x_m;
    inject(&A, "probe_stuck,axis=x");
    inject(&A, "probe_saturate,axis=y,sign=-1");
    inject(&A, "accel_offset,offset_m_s2=3");
    run(&A, NULL, &y, 5);
    TEST_ASSERT_TRUE(y.probe_x_m == px);
    TEST_ASSERT_TRUE(y.probe_y_m == -P.probe_range_m && y.probe_saturated);
    TEST_ASSERT_TRUE(fabs(y.accel_x_m_s2 - (A.truth.qdd[2] + 3.0)) <
                     10.0 * P.accel_noise_m_s2 + 1e-9);
}

static void test_motor(void)
{
    const plant_actuators_t u = {.motor_voltage_V = 12.0};
    /* jammed: a load above the drive's torque holds the shaft */
    init_sma(&A, 1);
    inject(&A, "motor_load,torque_N_m=0.5");
    run(&A, &u, NULL, 1000);
    TEST_ASSERT_TRUE(fabs(A.truth.omega_rad_s) < 0.5);
    /* open armature: no current */
    init_sma(&A, 1);
    run(&A, &u, NULL, 200);
    TEST_ASSERT_TRUE(A.truth.motor_current_A > 0.1);
    inject(&A, "motor_open");
    run(&A, &u, NULL, 10);
    TEST_ASSERT_TRUE(A.truth.motor_current_A == 0.0);
    /* shorted turns: lower back-emf, the same voltage reaches a higher speed */
    init_sma(&A, 1);
    init_sma(&B, 1);
    inject(&B, "motor_short,turns=0.3");
    const plant_actuators_t u3 = {.motor_voltage_V = 3.0};
    run(&A, &u3, NULL, 3000);
    run(&B, &u3, NULL, 3000);
    TEST_ASSERT_TRUE(B.truth.omega_rad_s > 1.2 * A.truth.omega_rad_s);
    /* slipping coupling: the rotor accelerates at the slip torque at most (on Ip alone), the
     * motor side runs ahead on its own inertia, and the back-EMF (the current) follows the
     * motor's speed while the encoder reads the rotor */
    init_sma(&A, 1);
    init_sma(&B, 1);
    const int slot = inject(&A, "coupling_slip,torque_N_m=0.005");
    run(&A, &u, NULL, 100);
    run(&B, &u, NULL, 100);
    TEST_ASSERT_TRUE(A.truth.omega_dot_rad_s2 <= 0.005 / P.Ip_kg_m2 + 1e-9);
    TEST_ASSERT_TRUE(A.truth.motor_omega_rad_s > 2.0 * A.truth.omega_rad_s);
    TEST_ASSERT_TRUE(A.truth.motor_omega_rad_s > B.truth.omega_rad_s);   /* less inertia */
    TEST_ASSERT_TRUE(A.truth.motor_current_A < B.truth.motor_current_A); /* more back-EMF */
    TEST_ASSERT_TRUE(B.truth.motor_omega_rad_s == B.truth.omega_rad_s);  /* rigid: one speed */
    /* the coupling grips again at the end of the window: one speed, momentum kept */
    const double L0 =
        P.Ip_kg_m2 * A.truth.omega_rad_s + P.motor_J_extra_kg_m2 * A.truth.motor_omega_rad_s;
    plant_sensors_t y;
    plant_actuators_t u0 = {.motor_voltage_V = 0.0};
    plant_fault_clear(&A, slot);
    TEST_ASSERT_EQUAL_INT64(0, plant_step_1ms(&A, &u0, &y));
    TEST_ASSERT_TRUE(A.truth.motor_omega_rad_s == A.truth.omega_rad_s);
    const double L1 = (P.Ip_kg_m2 + P.motor_J_extra_kg_m2) * A.truth.omega_rad_s;
    TEST_ASSERT_DOUBLE_WITHIN(0.02 * L0, L0, L1); /* 1 ms of drag and current decay */
}

static void test_mechanics(void)
{
    init_sma(&A, 1);
    inject(&A, "spring_broken,spring=pos_x");
    run(&A, NULL, NULL, 2);
    TEST_ASSERT_TRUE(A.truth.spring_tension_N[PLANT_SPRING_POS_X] == 0.0);
    TEST_ASSERT_TRUE(A.truth.spring_tension_N[PLANT_SPRING_NEG_X] > 0.0);
    /* rub: contact with a clearance far below the static offset of the shaft */
    init_sma(&A, 1);
    inject(&A, "rub,clearance_m=1e-6");
    plant_prescribe_speed(&A, 2.0 * PLANT_PI * 5.0, 0.0);
    run(&A, NULL, NULL, 200);
    TEST_ASSERT_TRUE(A.truth.contact_steps > 0);
    /* mass loss: larger whirl at the same speed */
    init_sma(&A, 1);
    init_sma(&B, 1);
    inject(&B, "imbalance,imbalance_kg_m2=60e-6");
    plant_prescribe_speed(&A, 2.0 * PLANT_PI * 8.0, 0.0);
    plant_prescribe_speed(&B, 2.0 * PLANT_PI * 8.0, 0.0);
    double amax = 0.0, bmax = 0.0;
    for (int i = 0; i < 4000; i++) {
        run(&A, NULL, NULL, 1);
        run(&B, NULL, NULL, 1);
        if (i > 2000) {
            amax = fmax(amax, fabs(A.truth.q[0]));
            bmax = fmax(bmax, fabs(B.truth.q[0]));
        }
    }
    TEST_ASSERT_TRUE(bmax > 2.0 * amax);
}

static void test_bus(void)
{
    init_sma(&A, 1);
    plant_bus_fault_t bf;
    run(&A, NULL, NULL, 10);
    plant_fault_bus(&A, &bf);
    TEST_ASSERT_FALSE(bf.silent || bf.clock_frozen || bf.babble_frames || bf.loss_fraction > 0.0);
    inject(&A, "clock_frozen");
    inject(&A, "bus_babble,frames=4");
    run(&A, NULL, NULL, 6);
    plant_fault_bus(&A, &bf);
    TEST_ASSERT_TRUE(bf.clock_frozen && bf.clock_lag == 5 && bf.babble_frames == 4);
    plant_fault_clear(&A, -1);
    inject(&A, "bus_loss,fraction=0.5");
    run(&A, NULL, NULL, 1);
    plant_fault_bus(&A, &bf);
    int dropped = 0;
    for (int i = 0; i < 10000; i++) {
        dropped += plant_fault_bus_drop(&A, bf.loss_fraction);
    }
    TEST_ASSERT_TRUE(dropped > 4800 && dropped < 5200);
}

/* the same seed and faults give the same bits, including the random kinds */
static void test_determinism(void)
{
    init_sma(&A, 3);
    init_sma(&B, 3);
    const char *specs[] = {"probe_noise,sigma_m=2e-4,start_s=0.1,period_s=0.05,duty=0.5",
                           "encoder_lost,fraction=0.3,start_s=0.2", "motor_short,start_s=0.3"};
    for (size_t i = 0; i < 3; i++) {
        inject(&A, specs[i]);
        inject(&B, specs[i]);
    }
    const plant_actuators_t u = {.motor_voltage_V = 8.0};
    plant_sensors_t ya, yb;
    for (int i = 0; i < 800; i++) {
        TEST_ASSERT_EQUAL_INT64(0, plant_step_1ms(&A, &u, &ya));
        TEST_ASSERT_EQUAL_INT64(0, plant_step_1ms(&B, &u, &yb));
        TEST_ASSERT_EQUAL_MEMORY(&yb, &ya, sizeof ya);
    }
    TEST_ASSERT_EQUAL_MEMORY(B.x, A.x, sizeof A.x);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_spec_round_trip);
    RUN_TEST(test_spec_errors);
    RUN_TEST(test_no_effect_before_onset);
    RUN_TEST(test_encoder);
    RUN_TEST(test_intermittent_and_records);
    RUN_TEST(test_heaters);
    RUN_TEST(test_thermocouples);
    RUN_TEST(test_probes_and_accels);
    RUN_TEST(test_motor);
    RUN_TEST(test_mechanics);
    RUN_TEST(test_bus);
    RUN_TEST(test_determinism);
    return UNITY_END();
}
