/*
 * Fuzz target: the plant config loader (plant_params_load_stream, the reader behind --params
 * of hil_plant_sim, rig_sil and the plant node; format in hil_plant/README.md), then, for a
 * file that loads and validates, plant_init and 20 ms of steps with a held actuator command.
 *
 * Input: the config file text. Invariants: the loader returns 0 or one of its documented codes
 * (PLANT_EIO, PLANT_EPARSE, PLANT_ENOENT, PLANT_EINVAL) with a non-empty message, and on 0
 * every parameter is finite and plant_params_validate agrees; a step returns 0 with a finite
 * state or the sticky PLANT_ENONFINITE (never a NaN reported as a result).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hil_plant/plant.h"
#include "fuzz_check.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static plant_params_t p;
    static plant_t pl;
    (void)plant_params_builtin(&p, (size > 0 && (data[0] & 1u)) ? "sma" : "steel");
    FILE *f = size > 0 ? fmemopen((void *)data, size, "r") : fopen("/dev/null", "r");
    CHECK(f != NULL);
    char err[256] = "";
    const int rc = plant_params_load_stream(&p, f, "fuzz.cfg", err, sizeof err);
    fclose(f);
    CHECK(rc == PLANT_OK || rc == PLANT_EIO || rc == PLANT_EPARSE || rc == PLANT_ENOENT ||
          rc == PLANT_EINVAL);
    if (rc != PLANT_OK) {
        CHECK(err[0] != '\0');
        return 0;
    }
    for (size_t i = 0; i < PLANT_N_PARAMS; i++) {
        double v = NAN;
        CHECK(plant_params_get(&p, plant_param_name(i), &v) == PLANT_OK);
        CHECK(isfinite(v));
    }
    CHECK(plant_params_validate(&p, err, sizeof err) == PLANT_OK);
    plant_init(&pl, &p, 30.0, 1u);
    if (pl.error != 0) {
        return 0;
    }
    const plant_actuators_t u = {.motor_voltage_V = 6.0, .heater_duty_a = 0.5, .heater_duty_b = 0};
    plant_sensors_t y;
    for (int k = 0; k < 20; k++) {
        const int s = plant_step_1ms(&pl, &u, &y);
        if (s != PLANT_OK) {
            CHECK(s == PLANT_ENONFINITE);
            CHECK(plant_step_1ms(&pl, &u, &y) == PLANT_ENONFINITE); /* sticky */
            return 0;
        }
        for (int i = 0; i < 4; i++) {
            CHECK(isfinite(pl.truth.q[i]));
        }
    }
    return 0;
}
