/* Spring geometry (eqs. 16-18), steel law and the reduced SMA law's complex modulus. */
#include <stddef.h>
#include <stdint.h>

#include "unity.h"
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "hil_plant/plant.h"
#include "hil_plant/spring.h"

static plant_params_t P;

/* Sum of the four exact spring forces on the housing at (x, y). */
static void spring_sum(const plant_params_t *p, double T, double x, double y, double *fx,
                       double *fy)
{
    *fx = 0.0;
    *fy = 0.0;
    for (int i = 0; i < PLANT_N_SPRINGS; i++) {
        plant_spring_geom_t g;
        plant_spring_geometry(i, p->spring_hp_m, x, y, 0.0, 0.0, &g);
        const double u = g.h_m - p->spring_h0_m;
        double N;
        if (p->spring_model == PLANT_SPRING_SMA) {
            plant_sma_coef_t c;
            plant_sma_coef(p, T, &c);
            N = plant_sma_backbone(p, &c, u);
        } else {
            N = plant_steel_tension(p, u);
        }
        double a, b;
        plant_spring_force(&g, p->spring_r_m, N, &a, &b);
        *fx += a;
        *fy += b;
    }
}

static void test_cs_at_hp(void)
{
    TEST_ASSERT_EQUAL_INT64(0, plant_params_builtin(&P, "steel"));
    const double cs_steel = plant_spring_cs(P.spring_hp_m, P.spring_r_m);
    TEST_ASSERT_TRUE(fabs(cs_steel - 0.52) < 0.005);
    TEST_ASSERT_EQUAL_INT64(0, plant_params_builtin(&P, "sma"));
    const double cs_sma = plant_spring_cs(P.spring_hp_m, P.spring_r_m);
    TEST_ASSERT_TRUE(fabs(cs_sma - 0.24) < 0.005);
    printf("cs(hp): steel %.4f, SMA %.4f\n", cs_steel, cs_sma);
}

/* eq. 18 from the exact geometry: central difference of the summed forces */
static void test_steel_lateral_stiffness(void)
{
    TEST_ASSERT_EQUAL_INT64(0, plant_params_builtin(&P, "steel"));
    const double d = 1e-6;
    double fxp, fyp, fxm, fym;
    spring_sum(&P, 25.0, d, 0.0, &fxp, &fyp);
    spring_sum(&P, 25.0, -d, 0.0, &fxm, &fym);
    const double kx = -(fxp - fxm) / (2.0 * d);
    spring_sum(&P, 25.0, 0.0, d, &fxp, &fyp);
    spring_sum(&P, 25.0, 0.0, -d, &fxm, &fym);
    const double ky = -(fyp - fym) / (2.0 * d);
    printf("steel lateral stiffness: kx %.1f N/m, ky %.1f N/m\n", kx, ky);
    TEST_ASSERT_TRUE(fabs(kx - 4024.0) < 40.24);
    TEST_ASSERT_TRUE(fabs(ky - 4024.0) < 40.24);
    /* the closed form and the damping matrix's Kst agree with it */
    TEST_ASSERT_TRUE(fabs(plant_spring_lateral_stiffness(&P, 25.0) - kx) < 1.0);
    TEST_ASSERT_TRUE(fabs(P.ck_Kst_N_m - kx) < 1.0);
}

/* at rest the pre-tensions cancel; the four faces are mirror images of each other */
static void test_symmetry(void)
{
    TEST_ASSERT_EQUAL_INT64(0, plant_params_builtin(&P, "steel"));
    double fx, fy, gx, gy;
    spring_sum(&P, 25.0, 0.0, 0.0, &fx, &fy);
    TEST_ASSERT_TRUE(fabs(fx) < 1e-12 && fabs(fy) < 1e-12);
    spring_sum(&P, 25.0, 1.3e-3, -0.7e-3, &fx, &fy);
    spring_sum(&P, 25.0, -1.3e-3, -0.7e-3, &gx, &gy);
    TEST_ASSERT_TRUE(fabs(fx + gx) < 1e-9 && fabs(fy - gy) < 1e-9);
    /* swapping x and y swaps the force components */
    spring_sum(&P, 25.0, 1.3e-3, 0.0, &fx, &fy);
    spring_sum(&P, 25.0, 0.0, 1.3e-3, &gx, &gy);
    TEST_ASSERT_TRUE(fabs(fx - gy) < 1e-9 && fabs(fy - gx) < 1e-9);
    /* a spring pulls the housing back towards its own face */
    plant_spring_geom_t g;
    plant_spring_geometry(PLANT_SPRING_NEG_X, P.spring_hp_m, 1e-3, 0.0, 0.0, 0.0, &g);
    plant_spring_force(&g, P.spring_r_m, 10.0, &fx, &fy);
    TEST_ASSERT_TRUE(fx < -9.99 && fabs(fy) < 1e-12);
    /* clamping shear: lateral force larger than the pure-tension share N sin(phi0) */
    plant_spring_geometry(PLANT_SPRING_NEG_Y, P.spring_hp_m, 1e-3, 0.0, 0.0, 0.0, &g);
    plant_spring_force(&g, P.spring_r_m, 10.0, &fx, &fy);
    TEST_ASSERT_TRUE(-fx > 10.0 * g.sphi * 1.4);
}

static void test_steel_law(void)
{
    TEST_ASSERT_EQUAL_INT64(0, plant_params_builtin(&P, "steel"));
    TEST_ASSERT_TRUE(fabs(plant_steel_tension(&P, 6e-3) - 9.6) < 1e-12);
    TEST_ASSERT_TRUE(fabs(plant_steel_tension(&P, 0.0) - 3.0) < 1e-12);
    TEST_ASSERT_TRUE(plant_steel_tension(&P, -1e-4) < 3.0);
}

/* rate of the hysteretic force: elastic at z = 0, saturates at zs */
static void test_sma_hysteretic_element(void)
{
    TEST_ASSERT_EQUAL_INT64(0, plant_params_builtin(&P, "sma"));
    plant_sma_coef_t c;
    plant_sma_coef(&P, 30.0, &c);
    TEST_ASSERT_TRUE(fabs(plant_sma_zdot(&P, &c, 0.0, 1e-3) - c.kh_N_m * 1e-3) < 1e-12);
    TEST_ASSERT_TRUE(fabs(plant_sma_zdot(&P, &c, c.zs_N, 1e-3)) < 1e-9);
    TEST_ASSERT_TRUE(plant_sma_zdot(&P, &c, c.zs_N, -1e-3) < 0.0);
    /* backbone through (0,0), F0 and slope kb at u0 */
    TEST_ASSERT_TRUE(fabs(plant_sma_backbone(&P, &c, 0.0)) < 1e-12);
    TEST_ASSERT_TRUE(fabs(plant_sma_backbone(&P, &c, P.sma_u0_m) - c.F0_N) < 1e-9);
    const double h = 1e-7;
    const double slope =
        (plant_sma_backbone(&P, &c, P.sma_u0_m + h) - plant_sma_backbone(&P, &c, P.sma_u0_m - h)) /
        (2.0 * h);
    TEST_ASSERT_TRUE(fabs(slope - c.kb_N_m) < 1e-3 * c.kb_N_m);
    /* temperatures between nodes interpolate, outside are held */
    plant_sma_coef_t c40, c20;
    plant_sma_coef(&P, 40.0, &c40);
    plant_sma_coef(&P, 20.0, &c20);
    TEST_ASSERT_TRUE(c40.F0_N > P.sma_F0_lo_N && c40.F0_N < P.sma_F0_mid_N);
    TEST_ASSERT_TRUE(c20.F0_N == P.sma_F0_lo_N);
}

/* the wide element: rate 1/uy2 per unit deflection rate at y = 0, saturates at |y| = 1,
 * unloads elastically; its strength falls with temperature (gone at 70 degC) */
static void test_sma_wide_element(void)
{
    TEST_ASSERT_EQUAL_INT64(0, plant_params_builtin(&P, "sma"));
    TEST_ASSERT_TRUE(fabs(plant_sma_y2dot(&P, 0.0, 1e-3) - 1e-3 / P.sma_uy2_m) < 1e-12);
    TEST_ASSERT_TRUE(fabs(plant_sma_y2dot(&P, 1.0, 1e-3)) < 1e-12);
    TEST_ASSERT_TRUE(fabs(plant_sma_y2dot(&P, -1.0, -1e-3)) < 1e-12);
    TEST_ASSERT_TRUE(plant_sma_y2dot(&P, 1.0, -1e-3) < -1e-3 / P.sma_uy2_m); /* stiffer unloading */
    TEST_ASSERT_TRUE(plant_sma_y2dot(&P, 0.5, 1e-3) > 0.0 && plant_sma_y2dot(&P, 0.5, 1e-3) < 1.0);
    plant_sma_coef_t c30, c50, c70;
    plant_sma_coef(&P, 30.0, &c30);
    plant_sma_coef(&P, 50.0, &c50);
    plant_sma_coef(&P, 70.0, &c70);
    TEST_ASSERT_TRUE(c30.zs2_N > c50.zs2_N && c50.zs2_N > c70.zs2_N && c70.zs2_N >= 0.0);
    TEST_ASSERT_TRUE(c30.zs2_N == P.sma_zs2_lo_N && c70.zs2_N == P.sma_zs2_hi_N);
    /* a bad yield deflection or exponent is refused */
    char err[256];
    P.sma_uy2_m = 0.0;
    TEST_ASSERT_EQUAL_INT64(PLANT_EINVAL, plant_params_validate(&P, err, sizeof err));
    TEST_ASSERT_NOT_NULL(strstr(err, "sma_uy2_m"));
    TEST_ASSERT_EQUAL_INT64(0, plant_params_builtin(&P, "sma"));
    P.sma_zs2_mid_N = -0.1;
    TEST_ASSERT_EQUAL_INT64(PLANT_EINVAL, plant_params_validate(&P, err, sizeof err));
    TEST_ASSERT_NOT_NULL(strstr(err, "sma_zs2_mid_N"));
}

typedef struct {
    double T, Fs0_lo, Fs0_hi, ks_lo, ks_hi, eta_lo, eta_hi;
} band_t;

/* MODEL bands (project README, from the paper's Fig. 3 and Table 3) */
static const band_t BANDS[] = {
    {30.0, 5.0, 5.6, 0.80, 0.90, 0.06, 0.09},
    {50.0, 7.4, 8.0, 0.98, 1.04, 0.04, 0.07},
    {70.0, 9.0, 10.0, 1.34, 1.46, 0.03, 0.06},
};

static void test_sma_complex_modulus_bands(void)
{
    TEST_ASSERT_EQUAL_INT64(0, plant_params_builtin(&P, "sma"));
    const double amps_mm[] = {0.25, 0.5, 0.75, 1.0};
    const double freqs[] = {5.0, 10.0, 15.0};
    int bad = 0;
    for (size_t b = 0; b < 3; b++) {
        const band_t *B = &BANDS[b];
        for (size_t ia = 0; ia < 4; ia++) {
            for (size_t jf = 0; jf < 3; jf++) {
                plant_sma_modulus_t m;
                TEST_ASSERT_EQUAL_INT64(0, plant_sma_complex_modulus(&P, B->T, amps_mm[ia] * 1e-3,
                                                                     freqs[jf], 4, &m, NULL, NULL,
                                                                     0, NULL));
                const double ks = m.ks_N_m * 1e-3;
                bool ok = m.Fs0_N >= B->Fs0_lo && m.Fs0_N <= B->Fs0_hi && ks >= B->ks_lo &&
                          ks <= B->ks_hi;
                if (amps_mm[ia] >= 0.5) {
                    ok = ok && m.eta >= B->eta_lo && m.eta <= B->eta_hi;
                }
                printf("T %.0f A %.2f mm f %.0f Hz: Fs0 %.3f N ks %.3f N/mm eta %.4f%s\n", B->T,
                       amps_mm[ia], freqs[jf], m.Fs0_N, ks, m.eta, ok ? "" : "  OUT OF BAND");
                bad += ok ? 0 : 1;
            }
        }
    }
    TEST_ASSERT_EQUAL_INT64(0, bad);
}

/* loss grows with amplitude at 30 and 50 degC; hysteresis is much smaller at 70 degC */
static void test_sma_trends(void)
{
    TEST_ASSERT_EQUAL_INT64(0, plant_params_builtin(&P, "sma"));
    plant_sma_modulus_t a, b;
    for (int T = 30; T <= 50; T += 20) {
        TEST_ASSERT_EQUAL_INT64(
            0, plant_sma_complex_modulus(&P, T, 0.5e-3, 10.0, 4, &a, NULL, NULL, 0, NULL));
        TEST_ASSERT_EQUAL_INT64(
            0, plant_sma_complex_modulus(&P, T, 1.5e-3, 10.0, 4, &b, NULL, NULL, 0, NULL));
        TEST_ASSERT_TRUE(b.eta > a.eta);
    }
    plant_sma_modulus_t m30, m70;
    TEST_ASSERT_EQUAL_INT64(
        0, plant_sma_complex_modulus(&P, 30.0, 1.5e-3, 10.0, 4, &m30, NULL, NULL, 0, NULL));
    TEST_ASSERT_EQUAL_INT64(
        0, plant_sma_complex_modulus(&P, 70.0, 1.5e-3, 10.0, 4, &m70, NULL, NULL, 0, NULL));
    printf("eta at 1.5 mm: 30 degC %.4f, 70 degC %.4f\n", m30.eta, m70.eta);
    TEST_ASSERT_TRUE(m30.eta > 2.5 * m70.eta);
    /* 30 degC: the loss factor keeps growing to large amplitudes (the paper: ~14 %);
     * 70 degC: it peaks below 1 mm and falls to ~3 % at 2 mm, with a thin loop */
    plant_sma_modulus_t e30[3], e70[3];
    const double big_mm[3] = {1.0, 2.0, 3.0};
    for (int i = 0; i < 3; i++) {
        TEST_ASSERT_EQUAL_INT64(0, plant_sma_complex_modulus(&P, 30.0, big_mm[i] * 1e-3, 10.0, 4,
                                                             &e30[i], NULL, NULL, 0, NULL));
        TEST_ASSERT_EQUAL_INT64(0, plant_sma_complex_modulus(&P, 70.0, big_mm[i] * 1e-3, 10.0, 4,
                                                             &e70[i], NULL, NULL, 0, NULL));
        printf("A %.0f mm: eta 30 degC %.4f (loop %.3f mJ), 70 degC %.4f (loop %.3f mJ)\n",
               big_mm[i], e30[i].eta, 1e3 * e30[i].energy_J, e70[i].eta, 1e3 * e70[i].energy_J);
    }
    TEST_ASSERT_TRUE(e30[2].eta > e30[1].eta && e30[1].eta > e30[0].eta && e30[1].eta > 0.11);
    TEST_ASSERT_TRUE(e70[1].eta < e70[0].eta && e70[2].eta < e70[1].eta && e70[1].eta < 0.031);
    TEST_ASSERT_TRUE(e70[1].energy_J < 0.5 * e30[1].energy_J);
    /* the loop area equals pi A^2 kl (consistency of the two measurements) */
    TEST_ASSERT_TRUE(fabs(m30.energy_J - PLANT_PI * 1.5e-3 * 1.5e-3 * m30.kl_N_m) <
                     0.02 * m30.energy_J);
    /* rate independence: 5 and 15 Hz give the same loss factor */
    TEST_ASSERT_EQUAL_INT64(
        0, plant_sma_complex_modulus(&P, 30.0, 1e-3, 5.0, 4, &a, NULL, NULL, 0, NULL));
    TEST_ASSERT_EQUAL_INT64(
        0, plant_sma_complex_modulus(&P, 30.0, 1e-3, 15.0, 4, &b, NULL, NULL, 0, NULL));
    TEST_ASSERT_TRUE(fabs(a.eta - b.eta) < 0.002);
    /* bad arguments */
    TEST_ASSERT_EQUAL_INT64(
        PLANT_EINVAL, plant_sma_complex_modulus(&P, 30.0, 0.0, 10.0, 4, &a, NULL, NULL, 0, NULL));
    TEST_ASSERT_EQUAL_INT64(
        PLANT_EINVAL, plant_sma_complex_modulus(&P, 30.0, 1e-3, 10.0, 1, &a, NULL, NULL, 0, NULL));
}

/* First-harmonic stiffness of the lossless softening alone, ksoft d / sqrt(1 + (d/usoft)^2), at
 * amplitude A: (1 / (pi A)) * integral over a cycle of F(A sin t) sin t dt, by the midpoint
 * rule (independent of the plant's own sampling). */
static double soft_first_harmonic(double ksoft, double usoft, double A)
{
    const int n = 20000;
    double sum = 0.0;
    for (int i = 0; i < n; i++) {
        const double t = 2.0 * PLANT_PI * (i + 0.5) / n;
        const double d = A * sin(t);
        sum += ksoft * d / sqrt(1.0 + (d / usoft) * (d / usoft)) * sin(t);
    }
    return sum * (2.0 * PLANT_PI / n) / (PLANT_PI * A);
}

/* The lossless softening term: stiffer in small motions, no loss, interpolated in T like the
 * other law coefficients, absent by default. */
static void test_sma_lossless_softening(void)
{
    TEST_ASSERT_EQUAL_INT64(0, plant_params_builtin(&P, "sma"));
    TEST_ASSERT_TRUE(P.sma_ksoft_lo_N_m == 0.0 && P.sma_ksoft_mid_N_m == 0.0 &&
                     P.sma_ksoft_hi_N_m == 0.0);
    const plant_params_t base = P;
    const double ksoft[3] = {1000.0, 400.0, 0.0}, usoft = 0.8e-3, T[3] = {30.0, 50.0, 70.0};
    P.sma_ksoft_lo_N_m = ksoft[0];
    P.sma_ksoft_mid_N_m = ksoft[1];
    P.sma_ksoft_hi_N_m = ksoft[2];
    P.sma_usoft_m = usoft;
    char err[PLANT_ERR_MSG_SIZE];
    TEST_ASSERT_EQUAL_INT64(0, plant_params_validate(&P, err, sizeof err));
    const double amps_m[3] = {0.02e-3, 0.95e-3, 2e-3};
    for (int it = 0; it < 3; it++) {
        for (int ia = 0; ia < 3; ia++) {
            plant_sma_modulus_t m0, m1;
            TEST_ASSERT_EQUAL_INT64(0, plant_sma_complex_modulus(&base, T[it], amps_m[ia], 10.0, 4,
                                                                 &m0, NULL, NULL, 0, NULL));
            TEST_ASSERT_EQUAL_INT64(0, plant_sma_complex_modulus(&P, T[it], amps_m[ia], 10.0, 4,
                                                                 &m1, NULL, NULL, 0, NULL));
            const double want = soft_first_harmonic(ksoft[it], usoft, amps_m[ia]);
            printf("T %.0f A %.2f mm: ks %.1f -> %.1f N/m (soft %.1f), kl %.3f -> %.3f N/m\n",
                   T[it], amps_m[ia] * 1e3, m0.ks_N_m, m1.ks_N_m, want, m0.kl_N_m, m1.kl_N_m);
            /* the storage stiffness grows by the term's first harmonic; the loss not at all */
            TEST_ASSERT_DOUBLE_WITHIN(0.002 * ksoft[0], want, m1.ks_N_m - m0.ks_N_m);
            TEST_ASSERT_DOUBLE_WITHIN(1e-6 * m0.ks_N_m + 1e-9, m0.kl_N_m, m1.kl_N_m);
            TEST_ASSERT_DOUBLE_WITHIN(1e-9 + 1e-6 * fabs(m0.energy_J), m0.energy_J, m1.energy_J);
            if (ksoft[it] == 0.0) {
                TEST_ASSERT_TRUE(m1.ks_N_m == m0.ks_N_m && m1.Fs0_N == m0.Fs0_N);
            }
        }
        /* small motions see the whole ksoft, large ones a fraction of it */
        TEST_ASSERT_DOUBLE_WITHIN(0.03 * ksoft[it] + 1e-9, ksoft[it],
                                  soft_first_harmonic(ksoft[it], usoft, amps_m[0]));
        TEST_ASSERT_TRUE(soft_first_harmonic(ksoft[it], usoft, amps_m[2]) <= 0.5 * ksoft[it]);
        /* eq. 18: the lateral stiffness of the four springs takes 2 ksoft at the equilibrium */
        TEST_ASSERT_DOUBLE_WITHIN(1e-6,
                                  plant_spring_lateral_stiffness(&base, T[it]) + 2.0 * ksoft[it],
                                  plant_spring_lateral_stiffness(&P, T[it]));
    }
    /* the pre-tension is unchanged: the term is zero at u0 */
    plant_sma_coef_t c;
    plant_sma_coef(&P, 30.0, &c);
    plant_sma_coef_t c0;
    plant_sma_coef(&base, 30.0, &c0);
    TEST_ASSERT_TRUE(plant_sma_backbone(&P, &c, P.sma_u0_m) ==
                     plant_sma_backbone(&base, &c0, P.sma_u0_m));
    P.sma_usoft_m = 0.0;
    TEST_ASSERT_EQUAL_INT64(PLANT_EINVAL, plant_params_validate(&P, err, sizeof err));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_cs_at_hp);
    RUN_TEST(test_steel_lateral_stiffness);
    RUN_TEST(test_symmetry);
    RUN_TEST(test_steel_law);
    RUN_TEST(test_sma_hysteretic_element);
    RUN_TEST(test_sma_wide_element);
    RUN_TEST(test_sma_complex_modulus_bands);
    RUN_TEST(test_sma_trends);
    RUN_TEST(test_sma_lossless_softening);
    return UNITY_END();
}
