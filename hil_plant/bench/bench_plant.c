/* bench_plant: speed of the plant library (driven by hil_plant/bench/bench_plant.py).
 *
 *   bench_plant time CONFIG SCENARIO SIM_SECONDS
 *       -> "steps_per_cpu_s rt_factor_cpu cpu_s rt_factor_wall"
 *   bench_plant state CONFIG TEMP_C SPEED_HZ MS    -> final q, qd, z (one per line)
 *
 * CONFIG: steel, sma, linear (steel with the lumped eq.-18 springs); for state also
 *         NAME:FILE, a config file on top of the builtin set NAME (e.g. the twin).
 * SCENARIO: open  = prescribed 10 Hz speed and 30 degC air (the paper's simulations);
 *           full  = DC motor at 10 V, both heaters at 30 % duty with transport delay,
 *                   sensors with noise sampled every ms (what a HIL run exercises).
 */
#include "hil_plant/plant.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double clock_s(clockid_t id)
{
    struct timespec t;
    clock_gettime(id, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int setup(plant_params_t *p, const char *config)
{
    const char *file = strchr(config, ':');
    if (file != NULL) {
        char name[16];
        char err[256];
        const size_t n = (size_t)(file - config);
        if (n >= sizeof name) {
            return PLANT_EINVAL;
        }
        memcpy(name, config, n);
        name[n] = '\0';
        int rc = plant_params_builtin(p, name);
        if (rc == 0 && (rc = plant_params_load_file(p, file + 1, err, sizeof err)) != 0) {
            fprintf(stderr, "bench_plant: %s\n", err);
        }
        return rc;
    }
    if (strcmp(config, "linear") == 0) {
        (void)plant_params_builtin(p, "steel");
        p->spring_model = PLANT_SPRING_LINEAR;
        return 0;
    }
    return plant_params_builtin(p, config);
}

int main(int argc, char **argv)
{
    static plant_params_t p;
    static plant_t pl;
    if (argc == 5 && strcmp(argv[1], "time") == 0) {
        if (setup(&p, argv[2]) != 0) {
            fprintf(stderr, "bench_plant: unknown config %s\n", argv[2]);
            return 2;
        }
        const bool full = strcmp(argv[3], "full") == 0;
        const long ms = (long)(atof(argv[4]) * 1000.0);
        plant_init(&pl, &p, 30.0, 1);
        plant_actuators_t u = {0.0, 0.0, 0.0};
        if (full) {
            u = (plant_actuators_t){10.0, 0.3, 0.3};
        } else {
            plant_prescribe_speed(&pl, 2.0 * PLANT_PI * 10.0, 0.0);
            plant_prescribe_air(&pl, PLANT_CHAMBER_A, 30.0);
            plant_prescribe_air(&pl, PLANT_CHAMBER_B, 30.0);
        }
        plant_sensors_t y;
        const double t0 = clock_s(CLOCK_MONOTONIC), c0 = clock_s(CLOCK_PROCESS_CPUTIME_ID);
        for (long k = 0; k < ms; k++) {
            if (plant_step_1ms(&pl, &u, &y) != 0) {
                fprintf(stderr, "bench_plant: %s\n", plant_last_error(&pl));
                return 3;
            }
        }
        const double wall = clock_s(CLOCK_MONOTONIC) - t0;
        const double cpu = clock_s(CLOCK_PROCESS_CPUTIME_ID) - c0;
        const double steps = (double)ms * (double)pl.substeps;
        /* per CPU second (what one core does) and per wall second (includes time lost to
         * other processes on a shared machine) */
        printf("%.0f %.1f %.4f %.1f\n", steps / cpu, (double)ms * 1e-3 / cpu, cpu,
               (double)ms * 1e-3 / wall);
        return 0;
    }
    if (argc == 6 && strcmp(argv[1], "state") == 0) {
        if (setup(&p, argv[2]) != 0) {
            return 2;
        }
        const double T = atof(argv[3]);
        plant_init(&pl, &p, T, 1);
        plant_prescribe_speed(&pl, 2.0 * PLANT_PI * atof(argv[4]), 0.0);
        plant_prescribe_air(&pl, PLANT_CHAMBER_A, T);
        plant_prescribe_air(&pl, PLANT_CHAMBER_B, T);
        const long ms = atol(argv[5]);
        for (long k = 0; k < ms; k++) {
            if (plant_step_1ms(&pl, NULL, NULL) != 0) {
                return 3;
            }
        }
        for (int i = 0; i < 8; i++) {
            printf("%.17g\n", pl.x[i]);
        }
        for (int i = 0; i < PLANT_N_SPRINGS; i++) {
            printf("%.17g\n", pl.x[PLANT_X_Z + i]);
        }
        for (int i = 0; i < PLANT_N_SPRINGS; i++) {
            printf("%.17g\n", pl.x[PLANT_X_Y2 + i]);
        }
        return 0;
    }
    fprintf(stderr, "usage: bench_plant time CONFIG open|full SIM_S | state CONFIG T F MS\n");
    return 2;
}
