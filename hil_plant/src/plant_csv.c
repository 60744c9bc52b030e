/* plant_csv - see hil_plant/plant_csv.h. */
#include "hil_plant/plant_csv.h"

#include <math.h>

static const char *const FACE[PLANT_N_SPRINGS] = {"neg_x", "pos_x", "neg_y", "pos_y"};

int plant_csv_header(FILE *f)
{
    int bad = 0;
    bad |= fprintf(f, "t_s,speed_hz,alpha_rad,beta_rad,x_m,y_m,alpha_dot_rad_s,beta_dot_rad_s,"
                      "x_dot_m_s,y_dot_m_s") < 0;
    for (int i = 0; i < PLANT_N_SPRINGS; i++) {
        bad |= fprintf(f, ",spring_%s_tension_N,spring_%s_fx_N,spring_%s_fy_N", FACE[i], FACE[i],
                       FACE[i]) < 0;
    }
    for (int i = 0; i < PLANT_N_SPRINGS; i++) {
        bad |= fprintf(f, ",sma_z_%s_N", FACE[i]) < 0;
    }
    for (int i = 0; i < PLANT_N_SPRINGS; i++) {
        bad |= fprintf(f, ",sma_z2_%s_N", FACE[i]) < 0;
    }
    bad |= fprintf(f, ",air_a_degc,air_b_degc") < 0;
    for (int i = 0; i < PLANT_N_SPRINGS; i++) {
        bad |= fprintf(f, ",spring_%s_degc", FACE[i]) < 0;
    }
    bad |= fprintf(f, ",magnet_degc,rel_b_m,contact_force_N,contact_flag,probe_x_m,probe_y_m,"
                      "accel_x_m_s2,accel_y_m_s2,fault_active_bits") < 0;
    return bad ? -1 : 0;
}

int plant_csv_row(FILE *f, const plant_truth_t *t, const plant_sensors_t *y)
{
    int bad = 0;
    bad |= fprintf(f, "%.4f,%.6f,%.9e,%.9e,%.9e,%.9e,%.6e,%.6e,%.6e,%.6e", t->t_s,
                   t->omega_rad_s / (2.0 * PLANT_PI), t->q[0], t->q[1], t->q[2], t->q[3], t->qd[0],
                   t->qd[1], t->qd[2], t->qd[3]) < 0;
    for (int i = 0; i < PLANT_N_SPRINGS; i++) {
        bad |= fprintf(f, ",%.6f,%.6f,%.6f", t->spring_tension_N[i], t->spring_fx_N[i],
                       t->spring_fy_N[i]) < 0;
    }
    for (int i = 0; i < PLANT_N_SPRINGS; i++) {
        bad |= fprintf(f, ",%.6f", t->sma_z_N[i]) < 0;
    }
    for (int i = 0; i < PLANT_N_SPRINGS; i++) {
        bad |= fprintf(f, ",%.6f", t->sma_z2_N[i]) < 0;
    }
    bad |= fprintf(f, ",%.4f,%.4f", t->chamber_air_degc[0], t->chamber_air_degc[1]) < 0;
    for (int i = 0; i < PLANT_N_SPRINGS; i++) {
        bad |= fprintf(f, ",%.4f", t->spring_temp_degc[i]) < 0;
    }
    bad |= fprintf(f, ",%.4f,%.6e,%.4f,%d,%.6e,%.6e,%.5f,%.5f,%llu", t->magnet_temp_degc,
                   hypot(t->rel_b_m[0], t->rel_b_m[1]),
                   fmax(t->contact_force_N[0], t->contact_force_N[1]), y->contact ? 1 : 0,
                   y->probe_x_m, y->probe_y_m, y->accel_x_m_s2, y->accel_y_m_s2,
                   (unsigned long long)t->fault_active) < 0;
    return bad ? -1 : 0;
}

int plant_fault_log_events(plant_t *pl, FILE *f, const char *prefix)
{
    plant_fault_event_t ev[8];
    size_t n;
    int bad = 0;
    while ((n = plant_fault_events(pl, ev, sizeof ev / sizeof ev[0])) > 0) {
        for (size_t i = 0; i < n; i++) {
            bad |= fprintf(f, "%s: fault %s t_s=%.3f kind=%s index=%d slot=%d\n", prefix,
                           ev[i].onset ? "onset" : "end", ev[i].t_s,
                           plant_fault_kind_name(ev[i].kind), ev[i].index, ev[i].slot) < 0;
        }
    }
    if (pl->events_dropped > 0) {
        bad |= fprintf(f, "%s: fault records dropped %llu\n", prefix,
                       (unsigned long long)pl->events_dropped) < 0;
        pl->events_dropped = 0;
    }
    return bad ? -1 : 0;
}
