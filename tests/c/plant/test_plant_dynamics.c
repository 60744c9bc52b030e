/* Plant dynamics: numerics (energy, step halving), determinism, errors, drive, thermal,
 * sensors, contact. */
#include <stddef.h>
#include <stdint.h>

#include "unity.h"
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "hil_plant/plant.h"
#include "hil_plant/spring.h"

static plant_params_t P;
static plant_t PL, PL2;

static void run(plant_t *pl, long ms)
{
    for (long k = 0; k < ms; k++) {
        TEST_ASSERT_EQUAL_INT64(0, plant_step_1ms(pl, NULL, NULL));
    }
}

/* no damping, no forcing, linear springs, constant speed (gyroscopic terms on): the energy
 * of the 4-DOF system with its cubic bearing forces is a constant of motion */
static void test_energy_conservation(void)
{
    TEST_ASSERT_EQUAL_INT64(0, plant_params_builtin(&P, "steel"));
    P.spring_model = PLANT_SPRING_LINEAR;
    P.cm_1_s = 0.0;
    P.ck_s = 0.0;
    P.u_imb_kg_m2 = 0.0;
    P.e1_m = 0.0;
    P.e2_m = 0.0;
    plant_init(&PL, &P, 25.0, 1);
    plant_prescribe_speed(&PL, 2.0 * PLANT_PI * 10.0, 0.0);
    const double q[4] = {0.01, -0.006, 1.5e-3, -1.0e-3};
    const double qd[4] = {0.1, 0.2, -0.02, 0.01};
    plant_set_mech_state(&PL, q, qd);
    const double E0 = plant_mech_energy_J(&PL);
    double worst = 0.0;
    for (int k = 0; k < 10000; k++) {
        TEST_ASSERT_EQUAL_INT64(0, plant_step_1ms(&PL, NULL, NULL));
        worst = fmax(worst, fabs(plant_mech_energy_J(&PL) - E0) / E0);
    }
    printf("energy %.6e J, worst relative drift over 10 s %.3e\n", E0, worst);
    TEST_ASSERT_TRUE(worst < 1e-6);
    /* the cubic terms took part: the bearing-b radius was large */
    TEST_ASSERT_TRUE(hypot(PL.truth.rel_b_m[0], PL.truth.rel_b_m[1]) > 1e-4);
    /* and the check can fail: with damping on, energy drops far beyond 1e-6 */
    P.cm_1_s = 0.57;
    plant_init(&PL, &P, 25.0, 1);
    plant_prescribe_speed(&PL, 2.0 * PLANT_PI * 10.0, 0.0);
    plant_set_mech_state(&PL, q, qd);
    run(&PL, 1000);
    TEST_ASSERT_TRUE(fabs(plant_mech_energy_J(&PL) - E0) / E0 > 1e-3);
}

/* halving the physics step changes a 5 s response by less than 1e-6 rad */
static void step_halving(const char *config, double speed_hz)
{
    TEST_ASSERT_EQUAL_INT64(0, plant_params_builtin(&P, config));
    plant_init(&PL, &P, 30.0, 7);
    P.physics_dt_s = 50e-6;
    plant_init(&PL2, &P, 30.0, 7);
    plant_prescribe_speed(&PL, 0.0, 2.0 * PLANT_PI * speed_hz / 2.0);
    plant_prescribe_speed(&PL2, 0.0, 2.0 * PLANT_PI * speed_hz / 2.0);
    double worst = 0.0, peak = 0.0;
    for (int k = 0; k < 5000; k++) {
        if (k == 2000) {
            plant_prescribe_speed(&PL, 2.0 * PLANT_PI * speed_hz, 0.0);
            plant_prescribe_speed(&PL2, 2.0 * PLANT_PI * speed_hz, 0.0);
        }
        TEST_ASSERT_EQUAL_INT64(0, plant_step_1ms(&PL, NULL, NULL));
        TEST_ASSERT_EQUAL_INT64(0, plant_step_1ms(&PL2, NULL, NULL));
        for (int i = 0; i < 2; i++) {
            worst = fmax(worst, fabs(PL.truth.q[i] - PL2.truth.q[i]));
            peak = fmax(peak, fabs(PL.truth.q[i]));
        }
    }
    printf("%s: 100 us vs 50 us: max |d angle| %.3e rad (peak %.3e rad)\n", config, worst, peak);
    TEST_ASSERT_TRUE(peak > 1e-3);
    TEST_ASSERT_TRUE(worst < 1e-6);
}

static void test_step_halving_steel(void)
{
    step_halving("steel", 6.9);
}

static void test_step_halving_sma(void)
{
    step_halving("sma", 6.1);
}

/* the same seed and inputs give the same bits; another seed other noise */
static void test_determinism(void)
{
    TEST_ASSERT_EQUAL_INT64(0, plant_params_builtin(&P, "sma"));
    plant_init(&PL, &P, 25.0, 42);
    plant_init(&PL2, &P, 25.0, 42);
    plant_actuators_t u = {6.0, 0.3, 0.1};
    plant_sensors_t y1, y2;
    for (int k = 0; k < 500; k++) {
        TEST_ASSERT_EQUAL_INT64(0, plant_step_1ms(&PL, &u, &y1));
        TEST_ASSERT_EQUAL_INT64(0, plant_step_1ms(&PL2, &u, &y2));
        TEST_ASSERT_EQUAL_MEMORY(&y2, &y1, sizeof y1);
        TEST_ASSERT_EQUAL_MEMORY(&PL2.truth, &PL.truth, sizeof PL.truth);
    }
    plant_init(&PL2, &P, 25.0, 43);
    plant_init(&PL, &P, 25.0, 42);
    TEST_ASSERT_EQUAL_INT64(0, plant_step_1ms(&PL, &u, &y1));
    TEST_ASSERT_EQUAL_INT64(0, plant_step_1ms(&PL2, &u, &y2));
    TEST_ASSERT_TRUE(y1.probe_x_m != y2.probe_x_m);
    TEST_ASSERT_EQUAL_MEMORY(&PL2.truth, &PL.truth, sizeof PL.truth); /* noise never feeds back */
}

/* Later RK4 stages and sub-steps take sin, cos, exp and atan by addition theorems from a
 * reference evaluation (plant.c). The same run with libm everywhere must follow the same
 * trajectory up to rounding (measured: ~1e-15 over 0.3 s; the limit is 1e-12);
 * returns the largest difference relative to each state's largest magnitude and the largest
 * housing speed seen. */
static double increments_vs_libm(const char *config, double hxd_m_s, double *vmax)
{
    TEST_ASSERT_EQUAL_INT64(0, plant_params_builtin(&P, config));
    plant_init(&PL, &P, 50.0, 3);
    plant_init(&PL2, &P, 50.0, 3);
    PL2.exact_transcendentals = true;
    const double q[4] = {0.004, -0.003, 1.0e-3, -0.8e-3};
    const double qd[4] = {0.05, -0.04, hxd_m_s, -0.01};
    plant_set_mech_state(&PL, q, qd);
    plant_set_mech_state(&PL2, q, qd);
    const plant_actuators_t u = {10.0, 0.3, 0.3}; /* motor, chambers, heaters all running */
    double dmax[PLANT_NX] = {0}, xmax[PLANT_NX] = {0};
    *vmax = 0.0;
    for (int k = 0; k < 300; k++) {
        TEST_ASSERT_EQUAL_INT64(0, plant_step_1ms(&PL, &u, NULL));
        TEST_ASSERT_EQUAL_INT64(0, plant_step_1ms(&PL2, &u, NULL));
        for (int i = 0; i < PLANT_NX; i++) {
            dmax[i] = fmax(dmax[i], fabs(PL.x[i] - PL2.x[i]));
            xmax[i] = fmax(xmax[i], fabs(PL2.x[i]));
        }
        *vmax = fmax(*vmax, fmax(fabs(PL2.truth.qd[2]), fabs(PL2.truth.qd[3])));
    }
    double worst = 0.0;
    for (int i = 0; i < PLANT_NX; i++) {
        if (xmax[i] > 0.0) {
            worst = fmax(worst, dmax[i] / xmax[i]);
        }
    }
    printf("%s, housing speed up to %.3f m/s: increments vs libm %.2e\n", config, *vmax, worst);
    if (P.spring_model == PLANT_SPRING_SMA) {
        /* both hysteretic elements took part */
        printf("  |z| up to %.3g N, |y| up to %.3g\n", xmax[PLANT_X_Z], xmax[PLANT_X_Y2]);
        TEST_ASSERT_TRUE(xmax[PLANT_X_Z] > 1e-2 && xmax[PLANT_X_Y2] > 1e-2);
    }
    return worst;
}

static void test_increments_match_libm(void)
{
    double v;
    const double sma = increments_vs_libm("sma", 0.02, &v);
    TEST_ASSERT_TRUE(sma < 1e-12);
    TEST_ASSERT_TRUE(sma > 0.0); /* the increments were used (they round differently) */
    const double steel = increments_vs_libm("steel", 0.02, &v);
    TEST_ASSERT_TRUE(steel < 1e-12 && steel > 0.0);
    /* fast housing: increments of exp(-u/lambda) beyond the series bound (1/128 per step at
     * 0.23 m/s) fall back to libm, and the run still agrees */
    const double fast = increments_vs_libm("sma", 0.5, &v);
    TEST_ASSERT_TRUE(v > 0.3);
    TEST_ASSERT_TRUE(fast < 1e-12);
}

/* the plant's spring forces (vectorised in plant.c) are those of the spring module (the SMA
 * law also with its lossless softening set) */
static void test_spring_forces_match_spring_module(void)
{
    const char *configs[] = {"steel", "sma", "sma"};
    for (int n = 0; n < 3; n++) {
        TEST_ASSERT_EQUAL_INT64(0, plant_params_builtin(&P, configs[n]));
        if (n == 2) {
            P.sma_ksoft_lo_N_m = 900.0;
            P.sma_ksoft_mid_N_m = 300.0;
            P.sma_usoft_m = 0.7e-3;
        }
        plant_init(&PL, &P, 40.0, 1);
        const double q[4] = {0.002, -0.001, 1.7e-3, -0.9e-3};
        /* both hysteretic states away from zero, different per spring */
        const double z[4] = {0.11, -0.07, 0.03, -0.19}, y[4] = {0.4, -0.85, 0.2, 0.66};
        for (int i = 0; i < PLANT_N_SPRINGS; i++) {
            PL.x[PLANT_X_Z + i] = z[i];
            PL.x[PLANT_X_Y2 + i] = y[i];
        }
        plant_set_mech_state(&PL, q, NULL);
        plant_sma_coef_t c;
        plant_sma_coef(&P, 40.0, &c);
        for (int i = 0; i < PLANT_N_SPRINGS; i++) {
            plant_spring_geom_t g;
            plant_spring_geometry(i, P.spring_hp_m, q[2], q[3], 0.0, 0.0, &g);
            const double u = g.h_m - P.spring_h0_m;
            const bool sma = (P.spring_model == PLANT_SPRING_SMA);
            const double N = sma ? plant_sma_backbone(&P, &c, u) + z[i] + c.zs2_N * y[i]
                                 : plant_steel_tension(&P, u);
            TEST_ASSERT_TRUE(fabs(PL.truth.sma_z2_N[i] - (sma ? c.zs2_N * y[i] : 0.0)) <= 1e-15);
            double fx, fy;
            plant_spring_force(&g, P.spring_r_m, N, &fx, &fy);
            const plant_truth_t *t = &PL.truth;
            TEST_ASSERT_TRUE(fabs(t->spring_tension_N[i] - N) <= 1e-12 * fabs(N));
            TEST_ASSERT_TRUE(fabs(t->spring_fx_N[i] - fx) <= 1e-12 * fabs(N));
            TEST_ASSERT_TRUE(fabs(t->spring_fy_N[i] - fy) <= 1e-12 * fabs(N));
            TEST_ASSERT_TRUE(fabs(t->spring_defl_m[i] - u) <= 1e-15);
        }
    }
}

/* a NaN in the state stops the run, names the quantity and the time, and sticks */
static void test_nonfinite(void)
{
    TEST_ASSERT_EQUAL_INT64(0, plant_params_builtin(&P, "steel"));
    plant_init(&PL, &P, 25.0, 1);
    run(&PL, 12);
    const double q[4] = {0.0, NAN, 0.0, 0.0};
    plant_set_mech_state(&PL, q, NULL);
    TEST_ASSERT_EQUAL_INT64(PLANT_ENONFINITE, plant_step_1ms(&PL, NULL, NULL));
    printf("error: %s\n", plant_last_error(&PL));
    TEST_ASSERT_NOT_NULL(strstr(plant_last_error(&PL), "non-finite"));
    TEST_ASSERT_NOT_NULL(strstr(plant_last_error(&PL), "beta"));
    TEST_ASSERT_NOT_NULL(strstr(plant_last_error(&PL), "t = 0.0120"));
    TEST_ASSERT_EQUAL_INT64(PLANT_ENONFINITE, plant_step_1ms(&PL, NULL, NULL));
    /* a NaN command is refused the same way */
    plant_init(&PL, &P, 25.0, 1);
    plant_actuators_t u = {NAN, 0.0, 0.0};
    TEST_ASSERT_EQUAL_INT64(PLANT_ENONFINITE, plant_step_1ms(&PL, &u, NULL));
    TEST_ASSERT_NOT_NULL(strstr(plant_last_error(&PL), "actuator"));
}

/* DC motor: steady speed from the voltage balance, current limit on a hard start */
static void test_motor(void)
{
    TEST_ASSERT_EQUAL_INT64(0, plant_params_builtin(&P, "steel"));
    plant_init(&PL, &P, 25.0, 1);
    plant_actuators_t u = {24.0, 0.0, 0.0};
    double imax = 0.0;
    for (int k = 0; k < 300; k++) {
        TEST_ASSERT_EQUAL_INT64(0, plant_step_1ms(&PL, &u, NULL));
        imax = fmax(imax, PL.truth.motor_current_A);
    }
    printf("start at 24 V: peak current %.3f A\n", imax);
    TEST_ASSERT_TRUE(imax > 2.9 && imax < 3.05);
    u.motor_voltage_V = 6.0;
    run(&PL, 0);
    for (int k = 0; k < 8000; k++) {
        TEST_ASSERT_EQUAL_INT64(0, plant_step_1ms(&PL, &u, NULL));
    }
    /* V = R i + ke w, kt i = b w + Tc (tanh ~ 1) */
    const double ke = P.motor_ke_V_s_rad, R = P.motor_R_ohm;
    const double w = (6.0 - R * P.motor_Tc_N_m / P.motor_kt_N_m_A) /
                     (ke + R * P.motor_b_N_m_s / P.motor_kt_N_m_A);
    printf("6 V: speed %.3f rad/s, expected %.3f rad/s\n", PL.truth.omega_rad_s, w);
    TEST_ASSERT_TRUE(fabs(PL.truth.omega_rad_s - w) < 0.01 * w);
    /* the encoder follows the shaft angle: 2000 counts per revolution */
    plant_sensors_t y;
    TEST_ASSERT_EQUAL_INT64(0, plant_step_1ms(&PL, &u, &y));
    const double cnt = floor(PL.truth.theta_rad / (2.0 * PLANT_PI) * 2000.0);
    TEST_ASSERT_EQUAL_INT64((uint32_t)(int64_t)cnt, y.encoder_count);
}

/* heat chamber: 100 % duty -> 115 degC, 8 s time constant, 0.3 s transport delay; springs
 * follow with ~1.7 s, magnets with 30 s, thermocouples with 0.4 s */
static void test_thermal(void)
{
    TEST_ASSERT_EQUAL_INT64(0, plant_params_builtin(&P, "sma"));
    plant_init(&PL, &P, 25.0, 1);
    plant_actuators_t u = {0.0, 1.0, 0.0};
    for (int k = 0; k < 300; k++) {
        TEST_ASSERT_EQUAL_INT64(0, plant_step_1ms(&PL, &u, NULL));
    }
    TEST_ASSERT_TRUE(fabs(PL.truth.chamber_air_degc[0] - 25.0) < 1e-9); /* still delayed */
    for (int k = 0; k < 8000; k++) {
        TEST_ASSERT_EQUAL_INT64(0, plant_step_1ms(&PL, &u, NULL));
    }
    /* one time constant after the delay: 63.2 % of the 90 K rise */
    const double rise = (PL.truth.chamber_air_degc[0] - 25.0) / 90.0;
    printf("air A after delay + 8 s: %.2f degC (%.3f of the rise)\n", PL.truth.chamber_air_degc[0],
           rise);
    TEST_ASSERT_TRUE(fabs(rise - (1.0 - exp(-1.0))) < 0.01);
    TEST_ASSERT_TRUE(fabs(PL.truth.chamber_air_degc[1] - 25.0) < 1e-9);
    for (int k = 0; k < 80000; k++) {
        TEST_ASSERT_EQUAL_INT64(0, plant_step_1ms(&PL, &u, NULL));
    }
    TEST_ASSERT_TRUE(fabs(PL.truth.chamber_air_degc[0] - 115.0) < 0.01);
    /* chamber A springs are +X, +Y */
    TEST_ASSERT_TRUE(PL.truth.spring_temp_degc[PLANT_SPRING_POS_X] > 114.0);
    TEST_ASSERT_TRUE(PL.truth.spring_temp_degc[PLANT_SPRING_NEG_X] < 25.01);

    /* spring time constant: prescribed air step 70 -> 30 degC */
    plant_init(&PL, &P, 70.0, 1);
    plant_prescribe_air(&PL, PLANT_CHAMBER_A, 30.0);
    plant_prescribe_air(&PL, PLANT_CHAMBER_B, 30.0);
    run(&PL, 1700);
    const double Ts = PL.truth.spring_temp_degc[0];
    printf("spring after 1.7 s: %.2f degC; magnet %.2f degC\n", Ts, PL.truth.magnet_temp_degc);
    TEST_ASSERT_TRUE(fabs((70.0 - Ts) / 40.0 - (1.0 - exp(-1.0))) < 0.01);
    run(&PL, 3300); /* ~5 s in all: the springs have reached 30 degC within ~2 K */
    TEST_ASSERT_TRUE(PL.truth.spring_temp_degc[0] < 32.5);
    /* magnets: 30 s lag; the scale factor at 70 degC */
    plant_init(&PL, &P, 70.0, 1);
    TEST_ASSERT_TRUE(fabs(PL.truth.magnet_scale - pow(1.0 - 0.0011 * 45.0, 2.0)) < 1e-12);
    /* thermocouple: quantised to 0.01 degC, noise 0.03 degC */
    plant_sensors_t y;
    double sum = 0.0, sum2 = 0.0;
    for (int k = 0; k < 2000; k++) {
        TEST_ASSERT_EQUAL_INT64(0, plant_step_1ms(&PL, NULL, &y));
        TEST_ASSERT_TRUE(fabs(y.tc_a_degc * 100.0 - round(y.tc_a_degc * 100.0)) < 1e-6);
        sum += y.tc_a_degc - PL.x[PLANT_X_TC];
        sum2 += (y.tc_a_degc - PL.x[PLANT_X_TC]) * (y.tc_a_degc - PL.x[PLANT_X_TC]);
    }
    const double sd = sqrt(sum2 / 2000.0 - (sum / 2000.0) * (sum / 2000.0));
    printf("thermocouple noise sd %.4f degC\n", sd);
    TEST_ASSERT_TRUE(sd > 0.025 && sd < 0.035);
}

/* probes: 0.03 m x alpha, clipped at 1 mm; accelerometers: housing acceleration */
static void test_sensors(void)
{
    TEST_ASSERT_EQUAL_INT64(0, plant_params_builtin(&P, "steel"));
    P.probe_noise_m = 0.0;
    P.accel_noise_m_s2 = 0.0;
    P.contact_k_N_m = 0.0; /* the probe range (1 mm / 0.03 m) is beyond the clearance */
    P.contact_c_N_s_m = 0.0;
    plant_init(&PL, &P, 25.0, 1);
    const double q[4] = {0.01, -0.05, 0.0, 0.0};
    plant_set_mech_state(&PL, q, NULL);
    plant_sensors_t y;
    TEST_ASSERT_EQUAL_INT64(0, plant_step_1ms(&PL, NULL, &y));
    TEST_ASSERT_TRUE(fabs(y.probe_x_m - 0.03 * PL.truth.q[0]) < 1e-12);
    printf("probe y %.6e m (beta %.6f rad)\n", y.probe_y_m, PL.truth.q[1]);
    TEST_ASSERT_TRUE(y.probe_y_m == -1e-3 && y.probe_saturated);
    TEST_ASSERT_TRUE(fabs(y.accel_x_m_s2 - PL.truth.qdd[2]) < 1e-12);
    TEST_ASSERT_FALSE(y.accel_saturated);
}

/* contact: a shaft pushed beyond the 6.5 mm clearance is pushed back and reported */
static void test_contact(void)
{
    TEST_ASSERT_EQUAL_INT64(0, plant_params_builtin(&P, "steel"));
    plant_init(&PL, &P, 25.0, 1);
    const double q0[4] = {0.0, 0.0, 0.0, 0.0};
    const double qd[4] = {0.0, 3.0, 0.0, 0.0}; /* fast tilt towards +Y */
    plant_set_mech_state(&PL, q0, qd);
    bool seen = false;
    double fmax_N = 0.0, rmax = 0.0;
    plant_sensors_t y;
    for (int k = 0; k < 200; k++) {
        TEST_ASSERT_EQUAL_INT64(0, plant_step_1ms(&PL, NULL, &y));
        seen = seen || y.contact;
        fmax_N = fmax(fmax_N, PL.truth.contact_max_force_N);
        rmax = fmax(rmax, hypot(PL.truth.rel_b_m[0], PL.truth.rel_b_m[1]));
    }
    printf("contact: max force %.1f N, max radius %.3f mm, %llu sub-steps\n", fmax_N, rmax * 1e3,
           (unsigned long long)PL.contact_steps);
    TEST_ASSERT_TRUE(seen);
    TEST_ASSERT_TRUE(fmax_N > 1.0);
    TEST_ASSERT_TRUE(rmax < 6.5e-3 + 1e-3); /* the penalty stops it within ~1 mm */
    /* without contact stiffness the shaft would have gone further */
    P.contact_k_N_m = 0.0;
    P.contact_c_N_s_m = 0.0;
    plant_init(&PL, &P, 25.0, 1);
    plant_set_mech_state(&PL, q0, qd);
    double rfree = 0.0;
    for (int k = 0; k < 200; k++) {
        TEST_ASSERT_EQUAL_INT64(0, plant_step_1ms(&PL, NULL, NULL));
        rfree = fmax(rfree, hypot(PL.truth.rel_b_m[0], PL.truth.rel_b_m[1]));
    }
    printf("without contact: max radius %.3f mm\n", rfree * 1e3);
    TEST_ASSERT_TRUE(rfree > rmax + 0.5e-3);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_energy_conservation);
    RUN_TEST(test_step_halving_steel);
    RUN_TEST(test_step_halving_sma);
    RUN_TEST(test_determinism);
    RUN_TEST(test_increments_match_libm);
    RUN_TEST(test_spring_forces_match_spring_module);
    RUN_TEST(test_nonfinite);
    RUN_TEST(test_motor);
    RUN_TEST(test_thermal);
    RUN_TEST(test_sensors);
    RUN_TEST(test_contact);
    return UNITY_END();
}
