/* Parameter sets: builtins, name table, set/get, config file errors, validation. */
#include <stddef.h>
#include <stdint.h>

#include "unity.h"
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "hil_plant/plant.h"

static plant_params_t P;

static void test_builtins(void)
{
    TEST_ASSERT_EQUAL_INT64(0, plant_params_builtin(&P, "steel"));
    TEST_ASSERT_TRUE(P.spring_model == PLANT_SPRING_STEEL);
    TEST_ASSERT_TRUE(P.ck_s == 0.16e-3); /* the erratum, not the printed 16e-3 */
    TEST_ASSERT_TRUE(P.kappa1_N_m3 == 9.37e6 && P.u_imb_kg_m2 == 14.8e-6);
    char err[128];
    TEST_ASSERT_EQUAL_INT64(0, plant_params_validate(&P, err, sizeof err));
    TEST_ASSERT_EQUAL_INT64(0, plant_params_builtin(&P, "sma"));
    TEST_ASSERT_TRUE(P.spring_model == PLANT_SPRING_SMA && P.spring_hp_m == 12e-3);
    TEST_ASSERT_EQUAL_INT64(0, plant_params_validate(&P, err, sizeof err));
    TEST_ASSERT_EQUAL_INT64(PLANT_ENOENT, plant_params_builtin(&P, "brass"));
}

/* every field has a unique name and offset; set/get round-trips through the table */
static void test_name_table(void)
{
    TEST_ASSERT_EQUAL_INT64(0, plant_params_builtin(&P, "steel"));
    for (size_t i = 0; i < PLANT_N_PARAMS; i++) {
        const char *n = plant_param_name(i);
        TEST_ASSERT_NOT_NULL(n);
        TEST_ASSERT_NOT_NULL(plant_param_unit(i));
        TEST_ASSERT_NOT_NULL(plant_param_doc(i));
        for (size_t j = 0; j < i; j++) {
            TEST_ASSERT_NOT_EQUAL(0, strcmp(n, plant_param_name(j)));
        }
        TEST_ASSERT_EQUAL_INT64(0, plant_params_set(&P, n, 1000.0 + (double)i));
    }
    TEST_ASSERT_NULL(plant_param_name(PLANT_N_PARAMS));
    const double *raw = (const double *)(const void *)&P;
    for (size_t i = 0; i < PLANT_N_PARAMS; i++) {
        double v;
        TEST_ASSERT_EQUAL_INT64(0, plant_params_get(&P, plant_param_name(i), &v));
        TEST_ASSERT_TRUE(v == 1000.0 + (double)i);
    }
    /* every double slot of the struct was written by exactly one name */
    bool seen[PLANT_N_PARAMS] = {false};
    for (size_t i = 0; i < PLANT_N_PARAMS; i++) {
        const long k = lround(raw[i] - 1000.0);
        TEST_ASSERT_TRUE(k >= 0 && (size_t)k < PLANT_N_PARAMS);
        TEST_ASSERT_FALSE(seen[k]);
        seen[k] = true;
    }
    TEST_ASSERT_EQUAL_INT64(PLANT_ENOENT, plant_params_set(&P, "no_such_field", 1.0));
    TEST_ASSERT_EQUAL_INT64(PLANT_EINVAL, plant_params_set(&P, "mr_kg", NAN));
    TEST_ASSERT_TRUE(P.kc_N_m_rad == 1000.0 + 6.0); /* field 6, unchanged by the failed calls */
}

static const char *write_tmp(const char *text)
{
    static char path[64];
    snprintf(path, sizeof path, "/tmp/test_plant_params_%d.cfg", (int)getpid());
    FILE *f = fopen(path, "w");
    TEST_ASSERT_NOT_NULL(f);
    fputs(text, f);
    fclose(f);
    return path;
}

static void expect_error(const char *text, int code, const char *needle)
{
    char err[256] = "";
    TEST_ASSERT_EQUAL_INT64(0, plant_params_builtin(&P, "steel"));
    const char *path = write_tmp(text);
    TEST_ASSERT_EQUAL_INT64(code, plant_params_load_file(&P, path, err, sizeof err));
    printf("error: %s\n", err);
    TEST_ASSERT_NOT_NULL(strstr(err, path));
    TEST_ASSERT_NOT_NULL(strstr(err, needle));
    unlink(path);
}

static void test_config_file(void)
{
    char err[256] = "";
    TEST_ASSERT_EQUAL_INT64(0, plant_params_builtin(&P, "steel"));
    const char *path = write_tmp("# comment\n\nbase = sma\n  kappa1_N_m3 = 0   # no cubic\n"
                                 "kappa2_N_m3=0.0\r\nsma_F0_lo_N = 5.25e0\n");
    TEST_ASSERT_EQUAL_INT64(0, plant_params_load_file(&P, path, err, sizeof err));
    unlink(path);
    TEST_ASSERT_TRUE(P.spring_model == PLANT_SPRING_SMA);
    TEST_ASSERT_TRUE(P.kappa1_N_m3 == 0.0 && P.kappa2_N_m3 == 0.0 && P.sma_F0_lo_N == 5.25);

    expect_error("mr_kg = 0.6\nno_such = 1\n", PLANT_ENOENT, ":2: no_such: unknown field");
    expect_error("mr_kg = 0.6kg\n", PLANT_EPARSE, ":1: mr_kg: not a number");
    expect_error("mr_kg 0.6\n", PLANT_EPARSE, ":1: expected 'field = value'");
    expect_error("mr_kg =\n", PLANT_EPARSE, ":1: mr_kg: missing value");
    expect_error("mr_kg = nan\n", PLANT_EINVAL, ":1: mr_kg: value must be finite");
    expect_error("mr_kg = 1\nbase = sma\n", PLANT_EPARSE, ":2: base: must come before");
    expect_error("base = brass\n", PLANT_ENOENT, ":1: base: unknown configuration");
    expect_error("physics_dt_s = 3e-4\n", PLANT_EINVAL, ":1: physics_dt_s");
    expect_error("mr_kg = 1\nm2_kg = -1\n", PLANT_EINVAL, ":2: m2_kg: must be > 0");
    expect_error("mr_kg = 1e300\n", PLANT_EINVAL, ":1: mr_kg: 1e+300 is outside [0, 1000] kg");
    expect_error("base = sma\nsma_bw_n = 101\n", PLANT_EINVAL, ":2: sma_bw_n: 101 is outside");
    TEST_ASSERT_EQUAL_INT64(PLANT_EIO,
                            plant_params_load_file(&P, "/nonexistent/x.cfg", err, sizeof err));
    TEST_ASSERT_NOT_NULL(strstr(err, "/nonexistent/x.cfg"));
}

static void expect_set_error(const char *text, int code, const char *needle)
{
    char err[PLANT_ERR_MSG_SIZE] = "";
    const plant_params_t before = P;
    TEST_ASSERT_EQUAL_INT64(code, plant_params_set_text(&P, text, err, sizeof err));
    TEST_ASSERT_NOT_NULL(strstr(err, needle));
    TEST_ASSERT_EQUAL_MEMORY(&before, &P, sizeof P); /* a refused --set changes nothing */
}

static void test_set_text(void)
{
    char err[PLANT_ERR_MSG_SIZE] = "";
    TEST_ASSERT_EQUAL_INT64(0, plant_params_builtin(&P, "sma"));
    TEST_ASSERT_EQUAL_INT64(0, plant_params_set_text(&P, "kappa1_N_m3=-2.5e3", err, sizeof err));
    TEST_ASSERT_TRUE(P.kappa1_N_m3 == -2.5e3);
    expect_set_error("kappa1_N_m3", PLANT_EPARSE, "'kappa1_N_m3': not FIELD=NUMBER");
    expect_set_error("=1", PLANT_EPARSE, "not FIELD=NUMBER");
    expect_set_error("no_such=1", PLANT_ENOENT, "unknown field 'no_such'");
    expect_set_error("kappa1_N_m3=1x", PLANT_EPARSE, "not a number");
    expect_set_error("kappa1_N_m3=", PLANT_EPARSE, "not a number");
    expect_set_error("kappa1_N_m3=1e999", PLANT_EPARSE, "not a number");
    expect_set_error("kappa1_N_m3=nan", PLANT_EINVAL, "value must be finite");
    expect_set_error("kappa1_N_m3=-inf", PLANT_EINVAL, "value must be finite");
    char long_name[100];
    memset(long_name, 'a', sizeof long_name - 3);
    memcpy(long_name + sizeof long_name - 3, "=1", 3);
    expect_set_error(long_name, PLANT_ENOENT, "unknown field");
}

static void test_validate(void)
{
    char err[256];
    TEST_ASSERT_EQUAL_INT64(0, plant_params_builtin(&P, "sma"));
    P.physics_dt_s = 50e-6;
    TEST_ASSERT_EQUAL_INT64(0, plant_params_validate(&P, err, sizeof err));
    P.physics_dt_s = 30e-6;
    TEST_ASSERT_EQUAL_INT64(PLANT_EINVAL, plant_params_validate(&P, err, sizeof err));
    TEST_ASSERT_EQUAL_INT64(0, plant_params_builtin(&P, "sma"));
    P.heater_delay_s = 5.0;
    TEST_ASSERT_EQUAL_INT64(PLANT_EINVAL, plant_params_validate(&P, err, sizeof err));
    TEST_ASSERT_NOT_NULL(strstr(err, "heater_delay_s"));
    TEST_ASSERT_EQUAL_INT64(0, plant_params_builtin(&P, "sma"));
    P.sma_kb_mid_N_m = 3000.0; /* kb above the secant: backbone would fall */
    TEST_ASSERT_EQUAL_INT64(PLANT_EINVAL, plant_params_validate(&P, err, sizeof err));
    TEST_ASSERT_EQUAL_INT64(0, plant_params_builtin(&P, "sma"));
    P.spring_model = 3.0;
    TEST_ASSERT_EQUAL_INT64(PLANT_EINVAL, plant_params_validate(&P, err, sizeof err));
    TEST_ASSERT_NOT_NULL(strstr(err, "spring_model"));
    /* a plant initialised with bad params refuses to step and says why */
    static plant_t pl;
    plant_init(&pl, &P, 25.0, 1);
    TEST_ASSERT_EQUAL_INT64(PLANT_EINVAL, plant_step_1ms(&pl, NULL, NULL));
    TEST_ASSERT_NOT_NULL(strstr(plant_last_error(&pl), "spring_model"));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_builtins);
    RUN_TEST(test_name_table);
    RUN_TEST(test_config_file);
    RUN_TEST(test_set_text);
    RUN_TEST(test_validate);
    return UNITY_END();
}
