/* Parameter sets: builtins, name table, set/get, config file errors, validation. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "hil_plant/plant.h"

static plant_params_t P;

static void test_builtins(void **state)
{
    (void)state;
    assert_int_equal(plant_params_builtin(&P, "steel"), 0);
    assert_true(P.spring_model == PLANT_SPRING_STEEL);
    assert_true(P.ck_s == 0.16e-3); /* the erratum, not the printed 16e-3 */
    assert_true(P.kappa1_N_m3 == 9.37e6 && P.u_imb_kg_m2 == 14.8e-6);
    char err[128];
    assert_int_equal(plant_params_validate(&P, err, sizeof err), 0);
    assert_int_equal(plant_params_builtin(&P, "sma"), 0);
    assert_true(P.spring_model == PLANT_SPRING_SMA && P.spring_hp_m == 12e-3);
    assert_int_equal(plant_params_validate(&P, err, sizeof err), 0);
    assert_int_equal(plant_params_builtin(&P, "brass"), PLANT_ENOENT);
}

/* every field has a unique name and offset; set/get round-trips through the table */
static void test_name_table(void **state)
{
    (void)state;
    assert_int_equal(plant_params_builtin(&P, "steel"), 0);
    for (size_t i = 0; i < PLANT_N_PARAMS; i++) {
        const char *n = plant_param_name(i);
        assert_non_null(n);
        assert_non_null(plant_param_unit(i));
        assert_non_null(plant_param_doc(i));
        for (size_t j = 0; j < i; j++) {
            assert_string_not_equal(n, plant_param_name(j));
        }
        assert_int_equal(plant_params_set(&P, n, 1000.0 + (double)i), 0);
    }
    assert_null(plant_param_name(PLANT_N_PARAMS));
    const double *raw = (const double *)(const void *)&P;
    for (size_t i = 0; i < PLANT_N_PARAMS; i++) {
        double v;
        assert_int_equal(plant_params_get(&P, plant_param_name(i), &v), 0);
        assert_true(v == 1000.0 + (double)i);
    }
    /* every double slot of the struct was written by exactly one name */
    bool seen[PLANT_N_PARAMS] = {false};
    for (size_t i = 0; i < PLANT_N_PARAMS; i++) {
        const long k = lround(raw[i] - 1000.0);
        assert_true(k >= 0 && (size_t)k < PLANT_N_PARAMS);
        assert_false(seen[k]);
        seen[k] = true;
    }
    assert_int_equal(plant_params_set(&P, "no_such_field", 1.0), PLANT_ENOENT);
    assert_int_equal(plant_params_set(&P, "mr_kg", NAN), PLANT_EINVAL);
    assert_true(P.kc_N_m_rad == 1000.0 + 6.0); /* field 6, unchanged by the failed calls */
}

static const char *write_tmp(const char *text)
{
    static char path[64];
    snprintf(path, sizeof path, "/tmp/test_plant_params_%d.cfg", (int)getpid());
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs(text, f);
    fclose(f);
    return path;
}

static void expect_error(const char *text, int code, const char *needle)
{
    char err[256] = "";
    assert_int_equal(plant_params_builtin(&P, "steel"), 0);
    const char *path = write_tmp(text);
    assert_int_equal(plant_params_load_file(&P, path, err, sizeof err), code);
    printf("error: %s\n", err);
    assert_non_null(strstr(err, path));
    assert_non_null(strstr(err, needle));
    unlink(path);
}

static void test_config_file(void **state)
{
    (void)state;
    char err[256] = "";
    assert_int_equal(plant_params_builtin(&P, "steel"), 0);
    const char *path = write_tmp("# comment\n\nbase = sma\n  kappa1_N_m3 = 0   # no cubic\n"
                                 "kappa2_N_m3=0.0\r\nsma_F0_lo_N = 5.25e0\n");
    assert_int_equal(plant_params_load_file(&P, path, err, sizeof err), 0);
    unlink(path);
    assert_true(P.spring_model == PLANT_SPRING_SMA);
    assert_true(P.kappa1_N_m3 == 0.0 && P.kappa2_N_m3 == 0.0 && P.sma_F0_lo_N == 5.25);

    expect_error("mr_kg = 0.6\nno_such = 1\n", PLANT_ENOENT, ":2: no_such: unknown field");
    expect_error("mr_kg = 0.6kg\n", PLANT_EPARSE, ":1: mr_kg: not a number");
    expect_error("mr_kg 0.6\n", PLANT_EPARSE, ":1: expected 'field = value'");
    expect_error("mr_kg =\n", PLANT_EPARSE, ":1: mr_kg: missing value");
    expect_error("mr_kg = nan\n", PLANT_EINVAL, ":1: mr_kg: value must be finite");
    expect_error("mr_kg = 1\nbase = sma\n", PLANT_EPARSE, ":2: base: must come before");
    expect_error("base = brass\n", PLANT_ENOENT, ":1: base: unknown configuration");
    expect_error("physics_dt_s = 3e-4\n", PLANT_EINVAL, ":1: physics_dt_s");
    expect_error("mr_kg = 1\nm2_kg = -1\n", PLANT_EINVAL, ":2: m2_kg: must be > 0");
    assert_int_equal(plant_params_load_file(&P, "/nonexistent/x.cfg", err, sizeof err), PLANT_EIO);
    assert_non_null(strstr(err, "/nonexistent/x.cfg"));
}

static void test_validate(void **state)
{
    (void)state;
    char err[256];
    assert_int_equal(plant_params_builtin(&P, "sma"), 0);
    P.physics_dt_s = 50e-6;
    assert_int_equal(plant_params_validate(&P, err, sizeof err), 0);
    P.physics_dt_s = 30e-6;
    assert_int_equal(plant_params_validate(&P, err, sizeof err), PLANT_EINVAL);
    assert_int_equal(plant_params_builtin(&P, "sma"), 0);
    P.heater_delay_s = 5.0;
    assert_int_equal(plant_params_validate(&P, err, sizeof err), PLANT_EINVAL);
    assert_non_null(strstr(err, "heater_delay_s"));
    assert_int_equal(plant_params_builtin(&P, "sma"), 0);
    P.sma_kb_mid_N_m = 3000.0; /* kb above the secant: backbone would fall */
    assert_int_equal(plant_params_validate(&P, err, sizeof err), PLANT_EINVAL);
    assert_int_equal(plant_params_builtin(&P, "sma"), 0);
    P.spring_model = 3.0;
    assert_int_equal(plant_params_validate(&P, err, sizeof err), PLANT_EINVAL);
    assert_non_null(strstr(err, "spring_model"));
    /* a plant initialised with bad params refuses to step and says why */
    static plant_t pl;
    plant_init(&pl, &P, 25.0, 1);
    assert_int_equal(plant_step_1ms(&pl, NULL, NULL), PLANT_EINVAL);
    assert_non_null(strstr(plant_last_error(&pl), "spring_model"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_builtins),
        cmocka_unit_test(test_name_table),
        cmocka_unit_test(test_config_file),
        cmocka_unit_test(test_validate),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
