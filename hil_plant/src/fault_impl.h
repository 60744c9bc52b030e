/* Private hooks of the fault module into the plant step (plant.c). */
#ifndef HIL_PLANT_FAULT_IMPL_H
#define HIL_PLANT_FAULT_IMPL_H

#include "hil_plant/plant.h"

/* At plant_init: no fault, effects neutral (the parameters' own values), fault stream seeded
 * from the plant seed. */
void plant_fault_init(plant_t *pl, uint64_t seed);

/* At the start of each 1 ms period (period_ms = index of the period): evaluate every time
 * pattern, record onsets/ends, recompute pl->fx and pl->fault_active. */
void plant_fault_begin_period(plant_t *pl, int64_t period_ms);

/* After the sensors of a period were sampled: apply the sensor faults to *y. true_count is
 * the encoder count of the shaft angle before wrapping; nz the six noise draws of the sample
 * (probe x, y, accel x, y, thermocouple A, B), in units of one sigma. */
void plant_fault_sensors(plant_t *pl, plant_sensors_t *y, int64_t true_count, const double nz[6]);

#endif /* HIL_PLANT_FAULT_IMPL_H */
