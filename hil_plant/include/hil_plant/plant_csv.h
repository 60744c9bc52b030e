/*
 * plant_csv - the plant's CSV columns, written by one function for every runner
 * (build/hil_plant_sim and the controller's build/rig_sil), so their columns cannot drift.
 *
 * Columns (units in the names): t_s, speed_hz, alpha_rad, beta_rad, x_m, y_m, alpha_dot_rad_s,
 * beta_dot_rad_s, x_dot_m_s, y_dot_m_s, spring_<face>_tension_N/_fx_N/_fy_N, sma_z_<face>_N,
 * sma_z2_<face>_N for face = neg_x, pos_x, neg_y, pos_y, air_a_degc, air_b_degc,
 * spring_<face>_degc, magnet_degc, rel_b_m, contact_force_N, contact_flag, probe_x_m, probe_y_m,
 * accel_x_m_s2, accel_y_m_s2, fault_active_bits (bit 1 << kind of every injected fault active,
 * hil_plant/fault.h). Other tools parse these names: do not rename them.
 *
 * Neither function writes the line end: a runner appends its own columns (each starting with
 * ',') and then '\n'.
 */
#ifndef HIL_PLANT_PLANT_CSV_H
#define HIL_PLANT_PLANT_CSV_H

#include <stdio.h>

#include "hil_plant/plant.h"

/** Number of plant columns. */
#define PLANT_CSV_N_COLUMNS 45

/** Write the plant's column names. @return 0, or -1 on a write error. */
int plant_csv_header(FILE *f);

/** Write one row from the ground truth and the sensors of the same step. @return 0 or -1. */
int plant_csv_row(FILE *f, const plant_truth_t *t, const plant_sensors_t *y);

/** Write every fault onset/end the plant recorded since the last call (plant_fault_events)
 * as one line each, "PREFIX: fault onset|end t_s=T kind=K index=I slot=S", and count the
 * records the plant had to drop ("PREFIX: fault records dropped N"). @return 0 or -1. */
int plant_fault_log_events(plant_t *pl, FILE *f, const char *prefix);

#endif /* HIL_PLANT_PLANT_CSV_H */
