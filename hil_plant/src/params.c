/* Parameter sets: builtin configurations, name table, config-file loader, validation. */
#include "hil_plant/plant.h"
#include "hil_plant/spring.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define DEG (PLANT_PI / 180.0)

typedef struct {
    const char *name;
    size_t offset;
    const char *unit;
    const char *doc;
} param_desc_t;

#define P(field, unit, doc)                                                                        \
    {                                                                                              \
#field, offsetof(plant_params_t, field), unit, doc                                         \
    }
static const param_desc_t PARAMS[] = {
    P(g_m_s2, "m/s^2", "gravity"),
    P(mr_kg, "kg", "rotor mass"),
    P(m1_kg, "kg", "lower housing mass (moves in x)"),
    P(m2_kg, "kg", "upper housing mass (moves in x, y)"),
    P(It_kg_m2, "kg m^2", "rotor transverse inertia about the pivot"),
    P(Ip_kg_m2, "kg m^2", "rotor polar inertia"),
    P(kc_N_m_rad, "N m/rad", "coupling angular stiffness"),
    P(lg_m, "m", "pivot to rotor centre of mass"),
    P(l1_m, "m", "pivot to lower PMB"),
    P(l2_m, "m", "pivot to upper PMB"),
    P(fz1_N, "N", "lower PMB axial force"),
    P(fz2_N, "N", "upper PMB axial force at 25 degC magnets"),
    P(kb1_N_m, "N/m", "lower housing beam stiffness (x)"),
    P(kb2_N_m, "N/m", "upper housing beam stiffness (y)"),
    P(k1_N_m, "N/m", "lower PMB linear radial stiffness"),
    P(k2_N_m, "N/m", "upper PMB linear radial stiffness at 25 degC"),
    P(kappa1_N_m3, "N/m^3", "lower PMB cubic stiffness"),
    P(kappa2_N_m3, "N/m^3", "upper PMB cubic stiffness at 25 degC"),
    P(cm_1_s, "1/s", "mass-proportional damping"),
    P(ck_s, "s", "stiffness-proportional damping (erratum: 0.16e-3, not 16e-3)"),
    P(ck_Kst_N_m, "N/m", "lateral spring stiffness added to K in C, eq. 18 steel"),
    P(u_imb_kg_m2, "kg m^2", "imbalance moment"),
    P(phi_u_rad, "rad", "imbalance phase"),
    P(e1_m, "m", "lower PMB magnet eccentricity"),
    P(phi1_rad, "rad", "lower eccentricity phase"),
    P(e2_m, "m", "upper PMB magnet eccentricity"),
    P(phi2_rad, "rad", "upper eccentricity phase"),
    P(mag_remanence_coef_1_K, "1/K", "remanence drop per K; force ~ square"),
    P(mag_ref_degc, "degC", "temperature of the Table-2 values"),
    P(mag_tau_s, "s", "lag of magnet temperature to mean air temp [assumption]"),
    P(spring_model, "-", "PLANT_SPRING_STEEL / _SMA / _LINEAR (0/1/2)"),
    P(spring_hp_m, "m", "length at equilibrium (pre-tensioned)"),
    P(spring_h0_m, "m", "free (unloaded) length"),
    P(spring_r_m, "m", "mean coil radius r0, eq. 16"),
    P(spring_wire_c_m, "m", "wire radius c (heat transfer, eq. 4)"),
    P(steel_Kt_N_m, "N/m", "steel axial stiffness"),
    P(steel_Ft0_N, "N", "steel initial tension"),
    P(spring_Ksolid_N_m, "N/m", "axial stiffness for u < 0 (coils closed) [assumption]"),
    P(linear_K_N_m, "N/m", "PLANT_SPRING_LINEAR: lateral stiffness per axis (2 springs)"),
    P(sma_lambda_m, "m", "SMA backbone knee length [assumption]"),
    P(sma_u0_m, "m", "deflection where F0 and kb are given (= hp - h0)"),
    P(sma_T_lo_degc, "degC", "low temperature node"),
    P(sma_T_mid_degc, "degC", "middle temperature node"),
    P(sma_T_hi_degc, "degC", "high temperature node"),
    P(sma_F0_lo_N, "N", "backbone force at u0, low node"),
    P(sma_F0_mid_N, "N", "backbone force at u0, middle node"),
    P(sma_F0_hi_N, "N", "backbone force at u0, high node"),
    P(sma_kb_lo_N_m, "N/m", "backbone slope at u0, low node"),
    P(sma_kb_mid_N_m, "N/m", "backbone slope at u0, middle node"),
    P(sma_kb_hi_N_m, "N/m", "backbone slope at u0, high node"),
    P(sma_kh_lo_N_m, "N/m", "hysteretic initial stiffness, low node"),
    P(sma_kh_mid_N_m, "N/m", "hysteretic initial stiffness, middle node"),
    P(sma_kh_hi_N_m, "N/m", "hysteretic initial stiffness, high node"),
    P(sma_zs_lo_N, "N", "hysteretic saturation force, low node"),
    P(sma_zs_mid_N, "N", "hysteretic saturation force, middle node"),
    P(sma_zs_hi_N, "N", "hysteretic saturation force, high node"),
    P(sma_bw_n, "-", "Bouc-Wen exponent n"),
    P(sma_bw_beta, "0, 1", "Bouc-Wen beta / (beta + gamma), in"),
    P(sma_zs2_lo_N, "N", "wide hysteretic element strength, low node"),
    P(sma_zs2_mid_N, "N", "wide hysteretic element strength, middle node"),
    P(sma_zs2_hi_N, "N", "wide hysteretic element strength, high node"),
    P(sma_uy2_m, "m", "wide hysteretic element yield deflection"),
    P(sma_bw2_n, "-", "wide hysteretic element Bouc-Wen exponent"),
    P(sma_ksoft_lo_N_m, "N/m", "lossless softening stiffness at u0, low node"),
    P(sma_ksoft_mid_N_m, "N/m", "lossless softening stiffness at u0, middle node"),
    P(sma_ksoft_hi_N_m, "N/m", "lossless softening stiffness at u0, high node"),
    P(sma_usoft_m, "m", "lossless softening width (force saturates at ksoft usoft)"),
    P(spring_rho_kg_m3, "kg/m^3", "wire density (eq. 4)"),
    P(spring_cp_J_kgK, "J/(kg K)", "wire specific heat (eq. 4)"),
    P(spring_h_W_m2K, "W/(m^2 K)", "convection coefficient h^ (eq. 4), gives tau ~ 1.7 s"),
    P(motor_R_ohm, "ohm", "armature resistance"),
    P(motor_L_H, "H", "armature inductance"),
    P(motor_kt_N_m_A, "N m/A", "torque constant"),
    P(motor_ke_V_s_rad, "V s/rad", "back-emf constant"),
    P(motor_J_extra_kg_m2, "kg m^2", "inertia added to Ip (motor, coupling)"),
    P(motor_b_N_m_s, "N m s/rad", "viscous friction"),
    P(motor_Tc_N_m, "N m", "Coulomb friction"),
    P(motor_Tc_omega_rad_s, "rad/s", "Coulomb smoothing speed, tanh(w/w0)"),
    P(motor_supply_V, "V", "bridge supply, |V| limit"),
    P(motor_ilim_A, "-", "drive current limit [assumption]"),
    P(motor_ilim_tau_s, "s", "current-limit loop time constant"),
    P(chamber_tau_s, "s", "C_ch / G"),
    P(chamber_G_W_K, "W/K", "loss conductance to ambient"),
    P(heater_max_W, "W", "heater power at duty 1"),
    P(heater_delay_s, "s", "transport delay heater -> chamber air"),
    P(ambient_degc, "degC", "ambient temperature (plant_set_ambient changes it)"),
    P(tc_tau_s, "s", "thermocouple lag"),
    P(tc_noise_degc, "degC", "thermocouple white noise sigma"),
    P(tc_resolution_degc, "degC", "thermocouple quantisation step"),
    P(encoder_counts_rev, "-", "counts per revolution (quadrature)"),
    P(probe_height_m, "m", "probe height above the pivot"),
    P(probe_sens_V_m, "V/m", "probe sensitivity (8 mV/um), for boards"),
    P(probe_range_m, "m", "probe range, +/-"),
    P(probe_noise_m, "m", "probe white noise sigma"),
    P(accel_range_m_s2, "m/s^2", "accelerometer range, +/-"),
    P(accel_noise_m_s2, "m/s^2", "accelerometer white noise sigma"),
    P(current_noise_A, "A", "motor current sense white noise sigma"),
    P(contact_clearance_m, "m", "radial clearance at both bearings"),
    P(contact_k_N_m, "N/m", "penalty stiffness"),
    P(contact_c_N_s_m, "N s/m", "penalty damping (only while penetrating)"),
    P(contact_mu, "-", "Coulomb friction coefficient"),
    P(contact_v_eps_m_s, "m/s", "friction smoothing speed, tanh(v/v0)"),
    P(shaft_radius_m, "m", "shaft radius (surface speed, friction torque)"),
    P(physics_dt_s, "s", "physics sub-step; 1 ms must be an integer multiple (<= 100)"),
};
#undef P

#define N_DESC (sizeof(PARAMS) / sizeof(PARAMS[0]))
_Static_assert(N_DESC == PLANT_N_PARAMS, "every plant_params_t field needs a PARAMS entry");
_Static_assert(sizeof(plant_params_t) == PLANT_N_PARAMS * sizeof(double),
               "plant_params_t must hold doubles only");

/* The physical range of every field, closed [min, max] in the field's unit (hil_plant/README.md
 * "Parameter ranges" lists the same; a test compares them). plant_params_validate refuses a
 * value outside it with the field's name; the sign and consistency checks below come on top. */
typedef struct {
    const char *name;
    double min, max;
} param_range_t;
static const param_range_t RANGES[] = {
    {"g_m_s2", 0.0, 100.0},
    {"mr_kg", 0.0, 1e3},
    {"m1_kg", 0.0, 1e3},
    {"m2_kg", 0.0, 1e3},
    {"It_kg_m2", 0.0, 100.0},
    {"Ip_kg_m2", 0.0, 100.0},
    {"kc_N_m_rad", 0.0, 1e6},
    {"lg_m", 0.0, 10.0},
    {"l1_m", 0.0, 10.0},
    {"l2_m", 0.0, 10.0},
    {"fz1_N", -1e4, 1e4},
    {"fz2_N", -1e4, 1e4},
    {"kb1_N_m", 0.0, 1e9},
    {"kb2_N_m", 0.0, 1e9},
    {"k1_N_m", -1e9, 1e9},
    {"k2_N_m", -1e9, 1e9},
    {"kappa1_N_m3", 0.0, 1e13},
    {"kappa2_N_m3", 0.0, 1e13},
    {"cm_1_s", 0.0, 1e3},
    {"ck_s", 0.0, 1.0},
    {"ck_Kst_N_m", 0.0, 1e9},
    {"u_imb_kg_m2", -1.0, 1.0},
    {"phi_u_rad", -100.0, 100.0},
    {"e1_m", 0.0, 0.1},
    {"phi1_rad", -100.0, 100.0},
    {"e2_m", 0.0, 0.1},
    {"phi2_rad", -100.0, 100.0},
    {"mag_remanence_coef_1_K", 0.0, 0.1},
    {"mag_ref_degc", -50.0, 200.0},
    {"mag_tau_s", 0.0, 1e5},
    {"spring_model", 0.0, 2.0},
    {"spring_hp_m", 0.0, 1.0},
    {"spring_h0_m", 0.0, 1.0},
    {"spring_r_m", 0.0, 0.1},
    {"spring_wire_c_m", 0.0, 0.1},
    {"steel_Kt_N_m", 0.0, 1e7},
    {"steel_Ft0_N", 0.0, 1e4},
    {"spring_Ksolid_N_m", 0.0, 1e10},
    {"linear_K_N_m", 0.0, 1e9},
    {"sma_lambda_m", 0.0, 1.0},
    {"sma_u0_m", 0.0, 1.0},
    {"sma_T_lo_degc", -50.0, 200.0},
    {"sma_T_mid_degc", -50.0, 200.0},
    {"sma_T_hi_degc", -50.0, 200.0},
    {"sma_F0_lo_N", -1e4, 1e4},
    {"sma_F0_mid_N", -1e4, 1e4},
    {"sma_F0_hi_N", -1e4, 1e4},
    {"sma_kb_lo_N_m", -1e7, 1e7},
    {"sma_kb_mid_N_m", -1e7, 1e7},
    {"sma_kb_hi_N_m", -1e7, 1e7},
    {"sma_kh_lo_N_m", 0.0, 1e7},
    {"sma_kh_mid_N_m", 0.0, 1e7},
    {"sma_kh_hi_N_m", 0.0, 1e7},
    {"sma_zs_lo_N", 0.0, 1e4},
    {"sma_zs_mid_N", 0.0, 1e4},
    {"sma_zs_hi_N", 0.0, 1e4},
    {"sma_bw_n", 0.0, 100.0},
    {"sma_bw_beta", 0.0, 1.0},
    {"sma_zs2_lo_N", 0.0, 1e4},
    {"sma_zs2_mid_N", 0.0, 1e4},
    {"sma_zs2_hi_N", 0.0, 1e4},
    {"sma_uy2_m", 0.0, 1.0},
    {"sma_bw2_n", 0.0, 100.0},
    {"sma_ksoft_lo_N_m", 0.0, 1e5},
    {"sma_ksoft_mid_N_m", 0.0, 1e5},
    {"sma_ksoft_hi_N_m", 0.0, 1e5},
    {"sma_usoft_m", 0.0, 1.0},
    {"spring_rho_kg_m3", 0.0, 1e5},
    {"spring_cp_J_kgK", 0.0, 1e5},
    {"spring_h_W_m2K", 0.0, 1e6},
    {"motor_R_ohm", 0.0, 1e4},
    {"motor_L_H", 0.0, 10.0},
    {"motor_kt_N_m_A", 0.0, 100.0},
    {"motor_ke_V_s_rad", 0.0, 100.0},
    {"motor_J_extra_kg_m2", 0.0, 100.0},
    {"motor_b_N_m_s", 0.0, 1e3},
    {"motor_Tc_N_m", 0.0, 1e3},
    {"motor_Tc_omega_rad_s", 0.0, 1e4},
    {"motor_supply_V", 0.0, 1e4},
    {"motor_ilim_A", 0.0, 1e4},
    {"motor_ilim_tau_s", 0.0, 100.0},
    {"chamber_tau_s", 0.0, 1e5},
    {"chamber_G_W_K", 0.0, 1e5},
    {"heater_max_W", 0.0, 1e6},
    {"heater_delay_s", 0.0, 10.0},
    {"ambient_degc", -50.0, 200.0},
    {"tc_tau_s", 0.0, 1e3},
    {"tc_noise_degc", 0.0, 100.0},
    {"tc_resolution_degc", 0.0, 100.0},
    {"encoder_counts_rev", 0.0, 1e9},
    {"probe_height_m", -10.0, 10.0},
    {"probe_sens_V_m", 0.0, 1e9},
    {"probe_range_m", 0.0, 1.0},
    {"probe_noise_m", 0.0, 1.0},
    {"accel_range_m_s2", 0.0, 1e6},
    {"accel_noise_m_s2", 0.0, 1e4},
    {"current_noise_A", 0.0, 1e3},
    {"contact_clearance_m", 0.0, 1.0},
    {"contact_k_N_m", 0.0, 1e12},
    {"contact_c_N_s_m", 0.0, 1e9},
    {"contact_mu", 0.0, 10.0},
    {"contact_v_eps_m_s", 0.0, 100.0},
    {"shaft_radius_m", 0.0, 1.0},
    {"physics_dt_s", 1e-5, 1e-3},
};
_Static_assert(sizeof RANGES / sizeof RANGES[0] == PLANT_N_PARAMS, "every field needs a range");

const char *plant_param_name(size_t i)
{
    return i < N_DESC ? PARAMS[i].name : NULL;
}

const char *plant_param_unit(size_t i)
{
    return i < N_DESC ? PARAMS[i].unit : NULL;
}

const char *plant_param_doc(size_t i)
{
    return i < N_DESC ? PARAMS[i].doc : NULL;
}

static double *field_ptr(plant_params_t *p, size_t i)
{
    return (double *)(void *)((char *)p + PARAMS[i].offset);
}

static const param_desc_t *find(const char *field, size_t *index)
{
    for (size_t i = 0; i < N_DESC; i++) {
        if (strcmp(PARAMS[i].name, field) == 0) {
            *index = i;
            return &PARAMS[i];
        }
    }
    return NULL;
}

int plant_params_set(plant_params_t *p, const char *field, double value)
{
    size_t i;
    if (field == NULL || find(field, &i) == NULL) {
        return PLANT_ENOENT;
    }
    if (!isfinite(value)) {
        return PLANT_EINVAL;
    }
    *field_ptr(p, i) = value;
    return PLANT_OK;
}

int plant_params_get(const plant_params_t *p, const char *field, double *value)
{
    size_t i;
    if (field == NULL || find(field, &i) == NULL) {
        return PLANT_ENOENT;
    }
    *value = *field_ptr((plant_params_t *)p, i);
    return PLANT_OK;
}

/* Steel lateral stiffness of eq. 18 for the paper's steel springs (used in C for both). */
static void set_steel_springs(plant_params_t *p)
{
    p->spring_model = PLANT_SPRING_STEEL;
    p->spring_hp_m = 16e-3;
    p->spring_h0_m = 10e-3;
    p->spring_r_m = 6.25e-3 / 2.0;
    p->spring_wire_c_m = 0.75e-3 / 2.0;
    p->steel_Kt_N_m = 1.1e3;
    p->steel_Ft0_N = 3.0;
    p->spring_Ksolid_N_m = 1e5;
    p->spring_rho_kg_m3 = 7850.0;
    p->spring_cp_J_kgK = 490.0;
}

static void set_common(plant_params_t *p)
{
    memset(p, 0, sizeof(*p));
    /* Table 2 */
    p->g_m_s2 = 9.81;
    p->mr_kg = 0.616;
    p->m1_kg = 0.474;
    p->m2_kg = 1.410;
    p->It_kg_m2 = 31.2e-3;
    p->Ip_kg_m2 = 326e-6;
    p->kc_N_m_rad = 0.7;
    p->lg_m = 0.188;
    p->l1_m = 0.118;
    p->l2_m = 0.263;
    p->fz1_N = -0.01;
    p->fz2_N = -5.04;
    p->kb1_N_m = 1.18e3;
    p->kb2_N_m = 0.72e3;
    p->k1_N_m = 1.66e3;
    p->k2_N_m = 1.61e3;
    p->kappa1_N_m3 = 9.37e6;
    p->kappa2_N_m3 = 6.78e6;
    p->cm_1_s = 0.57;
    p->ck_s = 0.16e-3;
    p->u_imb_kg_m2 = 14.8e-6;
    p->phi_u_rad = 7.0 * DEG;
    p->e1_m = 0.11e-3;
    p->phi1_rad = 38.0 * DEG;
    p->e2_m = 0.14e-3;
    p->phi2_rad = -118.0 * DEG;
    /* magnets */
    p->mag_remanence_coef_1_K = 0.0011;
    p->mag_ref_degc = 25.0;
    p->mag_tau_s = 30.0;
    /* steel springs define the damping matrix of both configurations */
    set_steel_springs(p);
    p->ck_Kst_N_m = plant_spring_lateral_stiffness(p, 25.0);
    /* reduced SMA law (our fit to the paper's Fig. 3 / Table 3 bands, see README) */
    p->sma_u0_m = 6e-3;
    p->sma_lambda_m = 3e-3;
    p->sma_T_lo_degc = 30.0;
    p->sma_T_mid_degc = 50.0;
    p->sma_T_hi_degc = 70.0;
    p->sma_F0_lo_N = 5.3;
    p->sma_F0_mid_N = 7.7;
    p->sma_F0_hi_N = 9.5;
    p->sma_kb_lo_N_m = 487.0;
    p->sma_kb_mid_N_m = 739.0;
    p->sma_kb_hi_N_m = 1302.0;
    p->sma_kh_lo_N_m = 212.5;
    p->sma_kh_mid_N_m = 225.0;
    p->sma_kh_hi_N_m = 155.0;
    p->sma_zs_lo_N = 0.276;
    p->sma_zs_mid_N = 0.473;
    p->sma_zs_hi_N = 0.11;
    p->sma_bw_n = 0.5;
    p->sma_bw_beta = 1.0;
    p->sma_zs2_lo_N = 0.60;
    p->sma_zs2_mid_N = 0.24;
    p->sma_zs2_hi_N = 0.0;
    p->sma_uy2_m = 3e-3;
    p->sma_bw2_n = 2.0;
    p->sma_ksoft_lo_N_m = 0.0; /* the paper's law has no lossless softening */
    p->sma_ksoft_mid_N_m = 0.0;
    p->sma_ksoft_hi_N_m = 0.0;
    p->sma_usoft_m = 1e-3;
    /* DC motor + H-bridge [assumption] */
    p->motor_R_ohm = 2.0;
    p->motor_L_H = 1.0e-3;
    p->motor_kt_N_m_A = 0.045;
    p->motor_ke_V_s_rad = 0.045;
    p->motor_J_extra_kg_m2 = 40e-6;
    p->motor_b_N_m_s = 2e-5;
    p->motor_Tc_N_m = 3e-3;
    p->motor_Tc_omega_rad_s = 1.0;
    p->motor_supply_V = 24.0;
    p->motor_ilim_A = 3.0;
    p->motor_ilim_tau_s = 0.2e-3;
    /* heat chambers [assumption] */
    p->chamber_tau_s = 8.0;
    p->chamber_G_W_K = 5.0;
    p->heater_max_W = 450.0;
    p->heater_delay_s = 0.3;
    p->ambient_degc = 25.0;
    /* sensors [assumption] */
    p->tc_tau_s = 0.4;
    p->tc_noise_degc = 0.03;
    p->tc_resolution_degc = 0.01;
    p->encoder_counts_rev = 2000.0;
    p->probe_height_m = 0.03;
    p->probe_sens_V_m = 8e-3 / 1e-6;
    p->probe_range_m = 1e-3;
    p->probe_noise_m = 0.2e-6;
    p->accel_range_m_s2 = 50.0 * 9.81;
    p->accel_noise_m_s2 = 0.01;
    p->current_noise_A = 0.005;
    /* contact [assumption] */
    p->contact_clearance_m = 6.5e-3;
    p->contact_k_N_m = 2e6;
    p->contact_c_N_s_m = 300.0;
    p->contact_mu = 0.2;
    p->contact_v_eps_m_s = 0.05;
    p->shaft_radius_m = 8e-3;
    /* numerics */
    p->physics_dt_s = 100e-6;
}

/* Convection coefficient of eq. 4 that gives a spring time constant of 1.7 s. */
#define SPRING_TAU_S 1.7
static void set_spring_h(plant_params_t *p)
{
    p->spring_h_W_m2K =
        p->spring_rho_kg_m3 * p->spring_cp_J_kgK * p->spring_wire_c_m / (2.0 * SPRING_TAU_S);
}

int plant_params_builtin(plant_params_t *p, const char *name)
{
    if (p == NULL || name == NULL) {
        return PLANT_EINVAL;
    }
    if (strcmp(name, "steel") == 0) {
        set_common(p);
        set_spring_h(p);
        p->linear_K_N_m = plant_spring_lateral_stiffness(p, 25.0);
        return PLANT_OK;
    }
    if (strcmp(name, "sma") == 0) {
        set_common(p);
        p->spring_model = PLANT_SPRING_SMA;
        p->spring_hp_m = 12e-3;
        p->spring_h0_m = 6e-3;
        p->spring_r_m = 2.56e-3 / 2.0;
        p->spring_wire_c_m = 0.56e-3 / 2.0;
        p->spring_rho_kg_m3 = 6450.0;
        p->spring_cp_J_kgK = 837.0;
        set_spring_h(p);
        p->linear_K_N_m = plant_spring_lateral_stiffness(p, 25.0);
        return PLANT_OK;
    }
    return PLANT_ENOENT;
}

static void fmt(char *err, size_t size, const char *f, ...)
{
    if (err == NULL || size == 0) {
        return;
    }
    va_list ap;
    va_start(ap, f);
    vsnprintf(err, size, f, ap);
    va_end(ap);
}

/* A field's value: the whole of text a C floating-point literal (PLANT_EPARSE otherwise, also
 * on overflow), finite (PLANT_EINVAL: "inf", "nan"). */
static int parse_value(const char *text, double *value)
{
    char *end;
    errno = 0;
    const double v = strtod(text, &end);
    if (end == text || *end != '\0' || errno == ERANGE) {
        return PLANT_EPARSE;
    }
    if (!isfinite(v)) {
        return PLANT_EINVAL;
    }
    *value = v;
    return PLANT_OK;
}

int plant_params_set_text(plant_params_t *p, const char *assignment, char *err, size_t err_size)
{
    const char *eq = assignment != NULL ? strchr(assignment, '=') : NULL;
    char field[64];
    const size_t len = eq != NULL ? (size_t)(eq - assignment) : 0u;
    if (eq == NULL || len == 0u) {
        fmt(err, err_size, "'%s': not FIELD=NUMBER", assignment != NULL ? assignment : "");
        return PLANT_EPARSE;
    }
    if (len >= sizeof field) {
        fmt(err, err_size, "'%s': unknown field", assignment);
        return PLANT_ENOENT;
    }
    memcpy(field, assignment, len);
    field[len] = '\0';
    size_t idx;
    if (find(field, &idx) == NULL) {
        fmt(err, err_size, "'%s': unknown field '%s'", assignment, field);
        return PLANT_ENOENT;
    }
    double v;
    const int rc = parse_value(eq + 1, &v);
    if (rc != PLANT_OK) {
        fmt(err, err_size, "'%s': %s", assignment,
            rc == PLANT_EPARSE ? "not a number" : "value must be finite");
        return rc;
    }
    *field_ptr(p, idx) = v;
    return PLANT_OK;
}

static char *trim(char *s)
{
    while (*s == ' ' || *s == '\t') {
        s++;
    }
    char *e = s + strlen(s);
    while (e > s && (e[-1] == ' ' || e[-1] == '\t' || e[-1] == '\r' || e[-1] == '\n')) {
        *--e = '\0';
    }
    return s;
}

int plant_params_load_file(plant_params_t *p, const char *path, char *err, size_t err_size)
{
    FILE *f = fopen(path, "r");
    if (f == NULL) {
        fmt(err, err_size, "%s: cannot open: %s", path, strerror(errno));
        return PLANT_EIO;
    }
    const int rc = plant_params_load_stream(p, f, path, err, err_size);
    fclose(f);
    return rc;
}

int plant_params_load_stream(plant_params_t *p, FILE *f, const char *path, char *err,
                             size_t err_size)
{
    char line[512];
    int lineno = 0;
    int rc = PLANT_OK;
    bool seen_field = false;
    int line_of[N_DESC]; /* line that set each field (0: not in the file) */
    memset(line_of, 0, sizeof line_of);
    while (fgets(line, sizeof line, f) != NULL) {
        lineno++;
        size_t len = strlen(line);
        if (len == sizeof line - 1 && line[len - 1] != '\n' && !feof(f)) {
            fmt(err, err_size, "%s:%d: line longer than %zu characters", path, lineno,
                sizeof line - 2);
            rc = PLANT_EPARSE;
            break;
        }
        char *hash = strchr(line, '#');
        if (hash != NULL) {
            *hash = '\0';
        }
        char *s = trim(line);
        if (*s == '\0') {
            continue;
        }
        char *eq = strchr(s, '=');
        if (eq == NULL) {
            fmt(err, err_size, "%s:%d: expected 'field = value', got '%s'", path, lineno, s);
            rc = PLANT_EPARSE;
            break;
        }
        *eq = '\0';
        char *key = trim(s);
        char *val = trim(eq + 1);
        if (*key == '\0') {
            fmt(err, err_size, "%s:%d: missing field name before '='", path, lineno);
            rc = PLANT_EPARSE;
            break;
        }
        if (strcmp(key, "base") == 0) {
            if (seen_field) {
                fmt(err, err_size, "%s:%d: base: must come before any field", path, lineno);
                rc = PLANT_EPARSE;
                break;
            }
            if (plant_params_builtin(p, val) != PLANT_OK) {
                fmt(err, err_size, "%s:%d: base: unknown configuration '%s' (steel, sma)", path,
                    lineno, val);
                rc = PLANT_ENOENT;
                break;
            }
            seen_field = true;
            continue;
        }
        seen_field = true;
        size_t idx;
        if (find(key, &idx) == NULL) {
            fmt(err, err_size, "%s:%d: %s: unknown field", path, lineno, key);
            rc = PLANT_ENOENT;
            break;
        }
        if (*val == '\0') {
            fmt(err, err_size, "%s:%d: %s: missing value", path, lineno, key);
            rc = PLANT_EPARSE;
            break;
        }
        double v;
        rc = parse_value(val, &v);
        if (rc == PLANT_EPARSE) {
            fmt(err, err_size, "%s:%d: %s: not a number: '%s'", path, lineno, key, val);
            break;
        }
        if (rc != PLANT_OK) {
            fmt(err, err_size, "%s:%d: %s: value must be finite", path, lineno, key);
            break;
        }
        *field_ptr(p, idx) = v;
        line_of[idx] = lineno;
    }
    if (rc == PLANT_OK && ferror(f)) {
        fmt(err, err_size, "%s: read error", path);
        rc = PLANT_EIO;
    }
    if (rc == PLANT_OK) {
        char verr[PLANT_ERR_MSG_SIZE];
        rc = plant_params_validate(p, verr, sizeof verr);
        if (rc != PLANT_OK) {
            /* name the line that set the offending field, if the file set it */
            char name[64];
            size_t n = strcspn(verr, ":");
            int at = 0;
            size_t idx;
            if (n < sizeof name) {
                memcpy(name, verr, n);
                name[n] = '\0';
                if (find(name, &idx) != NULL) {
                    at = line_of[idx];
                }
            }
            if (at > 0) {
                fmt(err, err_size, "%s:%d: %s", path, at, verr);
            } else {
                fmt(err, err_size, "%s: %s", path, verr);
            }
        }
    }
    return rc;
}

/* Validation table: field must be > 0 (POS), >= 0 (NONNEG). */
static const char *const POSITIVE[] = {
    "g_m_s2",
    "mr_kg",
    "m1_kg",
    "m2_kg",
    "It_kg_m2",
    "Ip_kg_m2",
    "l1_m",
    "l2_m",
    "mag_tau_s",
    "spring_hp_m",
    "spring_h0_m",
    "spring_r_m",
    "spring_wire_c_m",
    "spring_rho_kg_m3",
    "spring_cp_J_kgK",
    "spring_h_W_m2K",
    "sma_u0_m",
    "sma_zs_lo_N",
    "sma_zs_mid_N",
    "sma_zs_hi_N",
    "sma_bw_n",
    "sma_uy2_m",
    "sma_bw2_n",
    "sma_usoft_m",
    "motor_R_ohm",
    "motor_L_H",
    "motor_supply_V",
    "motor_ilim_A",
    "motor_ilim_tau_s",
    "motor_Tc_omega_rad_s",
    "chamber_tau_s",
    "chamber_G_W_K",
    "tc_tau_s",
    "tc_resolution_degc",
    "encoder_counts_rev",
    "probe_range_m",
    "accel_range_m_s2",
    "contact_clearance_m",
    "contact_v_eps_m_s",
    "physics_dt_s",
};
static const char *const NONNEG[] = {
    "kb1_N_m",
    "kb2_N_m",
    "kappa1_N_m3",
    "kappa2_N_m3",
    "cm_1_s",
    "ck_s",
    "ck_Kst_N_m",
    "e1_m",
    "e2_m",
    "mag_remanence_coef_1_K",
    "steel_Kt_N_m",
    "steel_Ft0_N",
    "spring_Ksolid_N_m",
    "linear_K_N_m",
    "sma_kh_lo_N_m",
    "sma_kh_mid_N_m",
    "sma_kh_hi_N_m",
    "sma_zs2_lo_N",
    "sma_zs2_mid_N",
    "sma_zs2_hi_N",
    "motor_J_extra_kg_m2",
    "motor_b_N_m_s",
    "motor_Tc_N_m",
    "heater_max_W",
    "heater_delay_s",
    "tc_noise_degc",
    "probe_noise_m",
    "accel_noise_m_s2",
    "current_noise_A",
    "contact_k_N_m",
    "contact_c_N_s_m",
    "contact_mu",
    "shaft_radius_m",
};

int plant_params_validate(const plant_params_t *p, char *err, size_t err_size)
{
    for (size_t i = 0; i < N_DESC; i++) {
        if (!isfinite(*field_ptr((plant_params_t *)p, i))) {
            fmt(err, err_size, "%s: not finite", PARAMS[i].name);
            return PLANT_EINVAL;
        }
    }
    for (size_t i = 0; i < sizeof POSITIVE / sizeof POSITIVE[0]; i++) {
        double v = 0.0;
        (void)plant_params_get(p, POSITIVE[i], &v);
        if (!(v > 0.0)) {
            fmt(err, err_size, "%s: must be > 0 (is %g)", POSITIVE[i], v);
            return PLANT_EINVAL;
        }
    }
    for (size_t i = 0; i < sizeof NONNEG / sizeof NONNEG[0]; i++) {
        double v = 0.0;
        (void)plant_params_get(p, NONNEG[i], &v);
        if (!(v >= 0.0)) {
            fmt(err, err_size, "%s: must be >= 0 (is %g)", NONNEG[i], v);
            return PLANT_EINVAL;
        }
    }
    for (size_t i = 0; i < N_DESC; i++) {
        const double v = *field_ptr((plant_params_t *)p, i);
        if (strcmp(RANGES[i].name, PARAMS[i].name) != 0) {
            fmt(err, err_size, "%s: the range table is out of order (params.c)", PARAMS[i].name);
            return PLANT_EINVAL;
        }
        if (!(v >= RANGES[i].min && v <= RANGES[i].max)) {
            fmt(err, err_size, "%s: %g is outside [%g, %g] %s", PARAMS[i].name, v, RANGES[i].min,
                RANGES[i].max, PARAMS[i].unit);
            return PLANT_EINVAL;
        }
    }
    const double m = p->spring_model;
    if (m != PLANT_SPRING_STEEL && m != PLANT_SPRING_SMA && m != PLANT_SPRING_LINEAR) {
        fmt(err, err_size, "spring_model: must be 0 (steel), 1 (sma) or 2 (linear), is %g", m);
        return PLANT_EINVAL;
    }
    const double n_sub = 1e-3 / p->physics_dt_s;
    if (fabs(n_sub - round(n_sub)) > 1e-9 * n_sub || round(n_sub) < 1.0 || round(n_sub) > 100.0) {
        fmt(err, err_size, "physics_dt_s: 1 ms must be 1..100 whole steps (is %g s)",
            p->physics_dt_s);
        return PLANT_EINVAL;
    }
    if (p->heater_delay_s * 1000.0 > (double)(PLANT_HEATER_DELAY_MAX - 1)) {
        fmt(err, err_size, "heater_delay_s: at most %g s (PLANT_HEATER_DELAY_MAX)",
            (PLANT_HEATER_DELAY_MAX - 1) / 1000.0);
        return PLANT_EINVAL;
    }
    if (!(p->sma_T_lo_degc < p->sma_T_mid_degc && p->sma_T_mid_degc < p->sma_T_hi_degc)) {
        fmt(err, err_size, "sma_T_mid_degc: nodes must rise: lo < mid < hi");
        return PLANT_EINVAL;
    }
    if (!(p->sma_bw_beta >= 0.0 && p->sma_bw_beta <= 1.0)) {
        fmt(err, err_size, "sma_bw_beta: must be in [0, 1] (is %g)", p->sma_bw_beta);
        return PLANT_EINVAL;
    }
    if (m == PLANT_SPRING_SMA) {
        /* the backbone must rise over [0, 2 u0] at every node (Nb' is monotone in u) */
        const double T[3] = {p->sma_T_lo_degc, p->sma_T_mid_degc, p->sma_T_hi_degc};
        for (int i = 0; i < 3; i++) {
            plant_sma_coef_t c;
            plant_sma_coef(p, T[i], &c);
            const double lam = p->sma_lambda_m;
            const double s0 = c.kinf_N_m + c.D_N / lam;
            const double s1 = c.kinf_N_m + c.D_N / lam * exp(-2.0 * p->sma_u0_m / lam);
            if (!(s0 > 0.0) || !(s1 > 0.0)) {
                fmt(err, err_size,
                    "sma_kb_*_N_m: backbone slope not positive on [0, 2 u0] at %g degC "
                    "(F0, kb and lambda inconsistent)",
                    T[i]);
                return PLANT_EINVAL;
            }
        }
    }
    if (!(p->spring_hp_m > p->spring_h0_m)) {
        fmt(err, err_size, "spring_hp_m: must exceed spring_h0_m (springs are pre-tensioned)");
        return PLANT_EINVAL;
    }
    return PLANT_OK;
}
