/*
 * hil_plant — fixed-step model of the adaptive rotor rig (the "plant").
 *
 * Physics: S. Enemark, I. F. Santos, "Rotor-bearing system integrated with shape memory alloy
 * springs for ensuring adaptable dynamics and damping enhancement - Theory and experiment",
 * J. Sound Vib. 369 (2016) 29-49, doi:10.1016/j.jsv.2016.01.023 ("the paper"; eq. N are its
 * equation numbers). Everything the paper does not give is an [assumption] and is a named
 * parameter below; hil_plant/README.md lists them all.
 *
 * Contract
 *  - Caller-owned state: plant_t is a plain struct, no allocation anywhere in the library.
 *  - Time is advanced only by plant_step_1ms(): actuators are held for 1 ms (zero-order hold),
 *    physics runs in sub-steps of params.physics_dt_s (default 100 us, classic RK4), sensors
 *    are sampled once at the end of the period (1 kHz).
 *  - Determinism: the same params, seed and inputs give bit-identical outputs.
 *  - Errors: fallible calls return 0 or a negative PLANT_E* code. A NaN/Inf in the state is
 *    sticky: every later step returns PLANT_ENONFINITE and plant_last_error() names the
 *    quantity and the simulated time.
 *
 * Coordinates (paper section 2): q = {alpha, beta, x, y}. alpha, beta are rotor tilts about
 * Y and -X [rad] (alpha > 0 moves the shaft tip to +X, beta > 0 to +Y); x, y the upper-housing
 * displacement [m]; the lower housing moves with (x, 0). theta is the shaft angle [rad].
 */
#ifndef HIL_PLANT_PLANT_H
#define HIL_PLANT_PLANT_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "hil_plant/fault.h"

#ifdef __cplusplus
extern "C" {
#endif

#define PLANT_PI 3.14159265358979323846

/* ---- return codes ------------------------------------------------------------------------ */
#define PLANT_OK           0
#define PLANT_EINVAL       (-22) /* bad argument or parameter value (message in err/last_error) */
#define PLANT_ENOENT       (-2)  /* unknown builtin name / unknown parameter field */
#define PLANT_EIO          (-5)  /* config file cannot be read */
#define PLANT_EPARSE       (-74) /* config file syntax error */
#define PLANT_ENONFINITE   (-33) /* NaN or Inf in the state (sticky) */
#define PLANT_ERR_MSG_SIZE 192

/* ---- spring laws ------------------------------------------------------------------------- */
#define PLANT_SPRING_STEEL  0.0 /* N = Ft0 + Kt u (u >= 0), closed-coil steel */
#define PLANT_SPRING_SMA    1.0 /* reduced hysteretic NiTi law (hil_plant/sma.h) */
#define PLANT_SPRING_LINEAR 2.0 /* lumped small-motion stiffness (eq. 18), conservative */

/* Spring index: the housing face the spring is attached to (paper Fig. 1). */
enum {
    PLANT_SPRING_NEG_X = 0, /* chamber B */
    PLANT_SPRING_POS_X = 1, /* chamber A */
    PLANT_SPRING_NEG_Y = 2, /* chamber B */
    PLANT_SPRING_POS_Y = 3, /* chamber A */
    PLANT_N_SPRINGS = 4
};
enum { PLANT_CHAMBER_A = 0, PLANT_CHAMBER_B = 1, PLANT_N_CHAMBERS = 2 };

/* Capacity of the heater transport-delay line in 1 ms samples (limits heater_delay_s). */
#define PLANT_HEATER_DELAY_MAX 2000

/*
 * Every parameter, one double each, SI units in the name. The field list is also the
 * config-file key list (see plant_params_load_file). [A] = assumption (not in the paper).
 */
typedef struct {
    /* -- Table 2 of the paper: rotor, bearings, forcing -- */
    double g_m_s2;      /* gravity [m/s^2] */
    double mr_kg;       /* rotor mass [kg] */
    double m1_kg;       /* lower housing mass (moves in x) [kg] */
    double m2_kg;       /* upper housing mass (moves in x, y) [kg] */
    double It_kg_m2;    /* rotor transverse inertia about the pivot [kg m^2] */
    double Ip_kg_m2;    /* rotor polar inertia [kg m^2] */
    double kc_N_m_rad;  /* coupling angular stiffness [N m/rad] */
    double lg_m;        /* pivot to rotor centre of mass [m] */
    double l1_m;        /* pivot to lower PMB [m] */
    double l2_m;        /* pivot to upper PMB [m] */
    double fz1_N;       /* lower PMB axial force [N] */
    double fz2_N;       /* upper PMB axial force at 25 degC magnets [N] */
    double kb1_N_m;     /* lower housing beam stiffness (x) [N/m] */
    double kb2_N_m;     /* upper housing beam stiffness (y) [N/m] */
    double k1_N_m;      /* lower PMB linear radial stiffness [N/m] */
    double k2_N_m;      /* upper PMB linear radial stiffness at 25 degC [N/m] */
    double kappa1_N_m3; /* lower PMB cubic stiffness [N/m^3] */
    double kappa2_N_m3; /* upper PMB cubic stiffness at 25 degC [N/m^3] */
    double cm_1_s;      /* mass-proportional damping [1/s] */
    double ck_s;        /* stiffness-proportional damping [s] (erratum: 0.16e-3, not 16e-3) */
    double ck_Kst_N_m;  /* lateral spring stiffness added to K in C, eq. 18 steel [N/m] */
    double u_imb_kg_m2; /* imbalance moment [kg m^2] */
    double phi_u_rad;   /* imbalance phase [rad] */
    double e1_m;        /* lower PMB magnet eccentricity [m] */
    double phi1_rad;    /* lower eccentricity phase [rad] */
    double e2_m;        /* upper PMB magnet eccentricity [m] */
    double phi2_rad;    /* upper eccentricity phase [rad] */

    /* -- magnet temperature (upper bearing) -- */
    double mag_remanence_coef_1_K; /* remanence drop per K; force ~ square [1/K] */
    double mag_ref_degc;           /* temperature of the Table-2 values [degC] */
    double mag_tau_s;              /* lag of magnet temperature to mean air temp [s] [A] */

    /* -- springs: geometry and laws (paper section 2.2, eqs. 16-18) -- */
    double spring_model;      /* PLANT_SPRING_STEEL / _SMA / _LINEAR (0/1/2) [-] */
    double spring_hp_m;       /* length at equilibrium (pre-tensioned) [m] */
    double spring_h0_m;       /* free (unloaded) length [m] */
    double spring_r_m;        /* mean coil radius r0, eq. 16 [m] */
    double spring_wire_c_m;   /* wire radius c (heat transfer, eq. 4) [m] */
    double steel_Kt_N_m;      /* steel axial stiffness [N/m] */
    double steel_Ft0_N;       /* steel initial tension [N] */
    double spring_Ksolid_N_m; /* axial stiffness for u < 0 (coils closed) [N/m] [A] */
    double linear_K_N_m; /* PLANT_SPRING_LINEAR: lateral stiffness per axis (2 springs) [N/m] */

    /* -- reduced SMA law (hil_plant/spring.h), our design [A]: N = Nb(u,T) + z + zs2(T) y.
     *    Backbone Nb = kinf u + D (1 - exp(-u / lambda)) for u >= 0 (linear below 0), with
     *    kinf and D chosen so that Nb(u0) = F0(T) and Nb'(u0) = kb(T). z is a Bouc-Wen
     *    hysteretic force, dz/du = kh(T) [1 - (|z|/zs(T))^n (beta sgn(z du) + 1 - beta)];
     *    y (|y| <= 1) is a second, wide Bouc-Wen element of yield deflection uy2 and strength
     *    zs2(T), dy/du = [1 - |y|^n2 (beta sgn(y du) + 1 - beta)] / uy2.
     *    The (T) values interpolate linearly between three temperature nodes and are held
     *    constant outside [T_lo, T_hi]. -- */
    double sma_lambda_m;      /* backbone knee length lambda [m] */
    double sma_u0_m;          /* deflection where F0 and kb are given (= hp - h0) [m] */
    double sma_T_lo_degc;     /* low temperature node [degC] */
    double sma_T_mid_degc;    /* middle temperature node [degC] */
    double sma_T_hi_degc;     /* high temperature node [degC] */
    double sma_F0_lo_N;       /* backbone force at u0, low node [N] */
    double sma_F0_mid_N;      /* backbone force at u0, middle node [N] */
    double sma_F0_hi_N;       /* backbone force at u0, high node [N] */
    double sma_kb_lo_N_m;     /* backbone slope at u0, low node [N/m] */
    double sma_kb_mid_N_m;    /* backbone slope at u0, middle node [N/m] */
    double sma_kb_hi_N_m;     /* backbone slope at u0, high node [N/m] */
    double sma_kh_lo_N_m;     /* hysteretic initial stiffness, low node [N/m] */
    double sma_kh_mid_N_m;    /* hysteretic initial stiffness, middle node [N/m] */
    double sma_kh_hi_N_m;     /* hysteretic initial stiffness, high node [N/m] */
    double sma_zs_lo_N;       /* hysteretic saturation force, low node [N] */
    double sma_zs_mid_N;      /* hysteretic saturation force, middle node [N] */
    double sma_zs_hi_N;       /* hysteretic saturation force, high node [N] */
    double sma_bw_n;          /* Bouc-Wen exponent n [-] */
    double sma_bw_beta;       /* Bouc-Wen beta / (beta + gamma), in [0, 1] (both elements) [-] */
    double sma_zs2_lo_N;      /* wide hysteretic element strength zs2, low node [N] */
    double sma_zs2_mid_N;     /* wide hysteretic element strength zs2, middle node [N] */
    double sma_zs2_hi_N;      /* wide hysteretic element strength zs2, high node [N] */
    double sma_uy2_m;         /* wide element yield deflection uy2 (zs2 / initial stiffness) [m] */
    double sma_bw2_n;         /* wide element Bouc-Wen exponent n2 [-] */
    double sma_ksoft_lo_N_m;  /* lossless softening stiffness at u0, low node [N/m] */
    double sma_ksoft_mid_N_m; /* lossless softening stiffness at u0, middle node [N/m] */
    double sma_ksoft_hi_N_m;  /* lossless softening stiffness at u0, high node [N/m] */
    double sma_usoft_m;       /* lossless softening width: its force saturates at ksoft usoft [m] */
    double spring_rho_kg_m3;  /* wire density (eq. 4) [kg/m^3] */
    double spring_cp_J_kgK;   /* wire specific heat (eq. 4) [J/(kg K)] */
    double spring_h_W_m2K;    /* convection coefficient h^ (eq. 4), gives tau ~ 1.7 s [W/(m^2 K)] */

    /* -- DC motor + H-bridge, average model [A] -- */
    double motor_R_ohm;          /* armature resistance [ohm] */
    double motor_L_H;            /* armature inductance [H] */
    double motor_kt_N_m_A;       /* torque constant [N m/A] */
    double motor_ke_V_s_rad;     /* back-emf constant [V s/rad] */
    double motor_J_extra_kg_m2;  /* inertia added to Ip (motor, coupling) [kg m^2] */
    double motor_b_N_m_s;        /* viscous friction [N m s/rad] */
    double motor_Tc_N_m;         /* Coulomb friction [N m] */
    double motor_Tc_omega_rad_s; /* Coulomb smoothing speed, tanh(w/w0) [rad/s] */
    double motor_supply_V;       /* bridge supply, |V| limit [V] */
    double motor_ilim_A;         /* drive current limit [A] */
    double motor_ilim_tau_s;     /* current-limit loop time constant [s] */

    /* -- heat chambers (each) [A] -- */
    double chamber_tau_s;  /* C_ch / G [s] */
    double chamber_G_W_K;  /* loss conductance to ambient [W/K] */
    double heater_max_W;   /* heater power at duty 1 [W] */
    double heater_delay_s; /* transport delay heater -> chamber air [s] */
    double ambient_degc;   /* ambient temperature (plant_set_ambient changes it) [degC] */

    /* -- sensors [A] -- */
    double tc_tau_s;           /* thermocouple lag [s] */
    double tc_noise_degc;      /* thermocouple white noise sigma [degC] */
    double tc_resolution_degc; /* thermocouple quantisation step [degC] */
    double encoder_counts_rev; /* counts per revolution (quadrature) [-] */
    double probe_height_m;     /* probe height above the pivot [m] */
    double probe_sens_V_m;     /* probe sensitivity (8 mV/um), for boards [V/m] */
    double probe_range_m;      /* probe range, +/- [m] */
    double probe_noise_m;      /* probe white noise sigma [m] */
    double accel_range_m_s2;   /* accelerometer range, +/- [m/s^2] */
    double accel_noise_m_s2;   /* accelerometer white noise sigma [m/s^2] */
    double current_noise_A;    /* motor current sense white noise sigma [A] */

    /* -- rotor-bearing contact (penalty) [A] -- */
    double contact_clearance_m; /* radial clearance at both bearings [m] */
    double contact_k_N_m;       /* penalty stiffness [N/m] */
    double contact_c_N_s_m;     /* penalty damping (only while penetrating) [N s/m] */
    double contact_mu;          /* Coulomb friction coefficient [-] */
    double contact_v_eps_m_s;   /* friction smoothing speed, tanh(v/v0) [m/s] */
    double shaft_radius_m;      /* shaft radius (surface speed, friction torque) [m] */

    /* -- numerics -- */
    double physics_dt_s; /* physics sub-step; 1 ms must be an integer multiple (<= 100) [s] */
} plant_params_t;

/* Number of fields of plant_params_t (all doubles). */
#define PLANT_N_PARAMS (sizeof(plant_params_t) / sizeof(double))

/* Fill *p with a builtin configuration: "steel" or "sma". Returns 0 or PLANT_ENOENT. */
int plant_params_builtin(plant_params_t *p, const char *name);

/* Set one field by name (the struct field name, e.g. "kappa1_N_m3"). Returns 0,
 * PLANT_ENOENT (unknown field) or PLANT_EINVAL (non-finite value). */
int plant_params_set(plant_params_t *p, const char *field, double value);

/* Set one field from the text "FIELD=NUMBER" (a program's --set), NUMBER a C floating-point
 * literal. Returns 0, PLANT_EPARSE (not FIELD=NUMBER), PLANT_ENOENT (unknown field) or
 * PLANT_EINVAL (non-finite value), with "'text': why" in err (err_size bytes, may be NULL/0).
 * The range of the value is plant_params_validate's to judge, once all are set. */
int plant_params_set_text(plant_params_t *p, const char *assignment, char *err, size_t err_size);

/* Read one field by name into *value. Returns 0 or PLANT_ENOENT. */
int plant_params_get(const plant_params_t *p, const char *field, double *value);

/* Name, unit and doc string of field i (0 <= i < PLANT_N_PARAMS); NULL if out of range. */
const char *plant_param_name(size_t i);
const char *plant_param_unit(size_t i);
const char *plant_param_doc(size_t i);

/*
 * Apply a config file on top of *p. Format: UTF-8 text, one `field = value` per line, value a
 * C floating-point literal; '#' starts a comment; blank lines are ignored; the special line
 * `base = steel|sma` (first non-comment line only) resets *p to that builtin first.
 * Errors (PLANT_EIO, PLANT_EPARSE, PLANT_ENOENT, PLANT_EINVAL) write "path:line: field: why"
 * into err (err_size bytes, may be NULL/0). On error *p may hold the lines before the bad one.
 */
int plant_params_load_file(plant_params_t *p, const char *path, char *err, size_t err_size);

/* The same from an open stream (not closed here); path names it in messages. */
int plant_params_load_stream(plant_params_t *p, FILE *f, const char *path, char *err,
                             size_t err_size);

/* Check ranges and consistency (positive masses, dt divides 1 ms, delay fits the buffer, ...).
 * Returns 0 or PLANT_EINVAL with a message naming the field. */
int plant_params_validate(const plant_params_t *p, char *err, size_t err_size);

/* ---- inputs and outputs ------------------------------------------------------------------ */

/* Actuator commands, held for one 1 ms period. */
typedef struct {
    double motor_voltage_V; /* H-bridge command, clamped to +/- supply [V] */
    double heater_duty_a;   /* chamber A heater duty, clamped to [0, 1] [-] */
    double heater_duty_b;   /* chamber B heater duty, clamped to [0, 1] [-] */
} plant_actuators_t;

/* Sensor readings at the end of a 1 ms period (what the real boards would see). */
typedef struct {
    uint32_t encoder_count; /* quadrature count, wraps modulo 2^32 [counts] */
    double probe_x_m;       /* shaft displacement at the probes, x, noisy, clipped [m] */
    double probe_y_m;       /* shaft displacement at the probes, y, noisy, clipped [m] */
    double accel_x_m_s2;    /* upper housing acceleration x, noisy, clipped [m/s^2] */
    double accel_y_m_s2;    /* upper housing acceleration y, noisy, clipped [m/s^2] */
    double tc_a_degc;       /* chamber A air thermocouple, lagged, noisy, quantised [degC] */
    double tc_b_degc;       /* chamber B air thermocouple [degC] */
    double motor_current_A; /* armature current sense, noisy (own noise stream) [A] */
    bool probe_saturated;   /* a probe reading hit its range this sample */
    bool accel_saturated;   /* an accelerometer reading hit its range this sample */
    bool contact;           /* rotor touched a bearing during this 1 ms period */
} plant_sensors_t;

/* Ground truth (noise-free), refreshed at the end of every plant_step_1ms(). */
typedef struct {
    double t_s;               /* simulated time [s] */
    double theta_rad;         /* shaft angle, unwrapped [rad] */
    double omega_rad_s;       /* shaft speed [rad/s] */
    double omega_dot_rad_s2;  /* shaft acceleration [rad/s^2] */
    double motor_omega_rad_s; /* motor-side speed [rad/s]: the shaft's, unless the coupling
                               * slips (coupling_slip fault) */
    double q[4];              /* alpha [rad], beta [rad], x [m], y [m] */
    double qd[4];             /* their rates [rad/s, rad/s, m/s, m/s] */
    double qdd[4];            /* their accelerations [rad/s^2, rad/s^2, m/s^2, m/s^2] */
    double motor_current_A;   /* armature current [A] */
    double motor_voltage_V;   /* voltage the bridge actually applies (after limits) [V] */
    double spring_tension_N[PLANT_N_SPRINGS];  /* axial tension N of each spring [N] */
    double spring_fx_N[PLANT_N_SPRINGS];       /* force of each spring on the housing, x [N] */
    double spring_fy_N[PLANT_N_SPRINGS];       /* force of each spring on the housing, y [N] */
    double spring_defl_m[PLANT_N_SPRINGS];     /* axial deflection u = h - h0 [m] */
    double spring_temp_degc[PLANT_N_SPRINGS];  /* spring wire temperature [degC] */
    double sma_z_N[PLANT_N_SPRINGS];           /* SMA hysteretic internal force z [N] */
    double sma_z2_N[PLANT_N_SPRINGS];          /* SMA wide-element force zs2(T) y [N] */
    double chamber_air_degc[PLANT_N_CHAMBERS]; /* chamber air temperature A, B [degC] */
    double heater_power_W[PLANT_N_CHAMBERS];   /* power reaching the air (after delay) [W] */
    double magnet_temp_degc;                   /* upper-bearing magnet temperature [degC] */
    double magnet_scale;                       /* s(T_mag) applied to k2, kappa2, fz2 [-] */
    double ambient_degc;                       /* ambient temperature now [degC] */
    double rel_a_m[2];          /* shaft-bearing relative displacement at bearing a (xa, ya) [m] */
    double rel_b_m[2];          /* same at bearing b (xb, yb) [m] */
    bool contact;               /* in contact at the end of the period */
    double contact_force_N[2];  /* radial contact force at bearing a, b (>= 0) [N] */
    double contact_max_force_N; /* largest radial contact force during the period [N] */
    uint64_t contact_steps;     /* physics sub-steps spent in contact since init (grows) [-] */
    uint64_t fault_active;      /* bit (1 << kind) of every injected fault active (fault.h) [-] */
} plant_truth_t;

/* ---- the plant --------------------------------------------------------------------------- */

/* Integrated state vector layout (private, documented for tests and debugging). */
enum {
    PLANT_X_Q = 0,        /* q[4] */
    PLANT_X_QD = 4,       /* qd[4] */
    PLANT_X_THETA = 8,    /* shaft angle */
    PLANT_X_OMEGA = 9,    /* shaft speed */
    PLANT_X_CURRENT = 10, /* motor current */
    PLANT_X_AIR = 11,     /* chamber air temperature A, B */
    PLANT_X_TSPRING = 13, /* spring temperatures [4] */
    PLANT_X_TMAG = 17,    /* magnet temperature */
    PLANT_X_Z = 18,       /* SMA hysteretic forces [4] */
    PLANT_X_TC = 22,      /* thermocouple lag states A, B */
    PLANT_X_Y2 = 24,      /* SMA wide-element states y [4] (dimensionless, |y| <= 1) */
    PLANT_X_SLIP = 28,    /* coupling slip speed: motor side - shaft [rad/s] (0 unless a
                             coupling_slip fault is active) */
    PLANT_NX = 29
};

/* Parameter-only constants of the SMA law, precomputed at init (private). */
typedef struct {
    double inv_lam;     /* 1 / lambda [1/m] */
    double E_lam;       /* exp(-u0 / lambda) / lambda [1/m] */
    double inv_den;     /* 1 / ((1 - E) - u0 E / lambda) [-] */
    double inv_dT[2];   /* 1 / (T_mid - T_lo), 1 / (T_hi - T_mid) [1/K] */
    double T_node[3];   /* T_lo, T_mid, T_hi [degC] */
    double node[2][6];  /* F0, kb, kh, zs, zs2, ksoft at T_lo and T_mid [N, N/m, N/m, N, N, N/m] */
    double slope[2][6]; /* their differences to the next node (T_mid, T_hi) */
    double u0;          /* sma_u0_m [m] */
    double bw_n;        /* Bouc-Wen n [-] */
    double bw_fac[3];   /* beta sgn + 1 - beta for sgn(z u') = -1, 0, 1 [-] */
    int bw_mode;        /* 1: n = 0.5 (sqrt), 2: n = 1, 3: n = 2, 0: pow */
    double inv_uy2;     /* 1 / sma_uy2_m [1/m] */
    double bw2_n;       /* wide element n2 [-] */
    int bw2_mode;       /* as bw_mode, for n2 */
    double inv_usoft;   /* 1 / sma_usoft_m [1/m] */
    bool soft;          /* a lossless softening stiffness is set at some node */
} plant_sma_const_t;

/* One injected fault and its run-time state (private). */
typedef struct {
    plant_fault_t f;
    bool used;
    bool active;         /* active in the current period */
    int64_t start_ms;    /* f.start_s in 1 ms periods */
    int64_t end_ms;      /* first period after the window; INT64_MAX = permanent */
    int64_t period_ms;   /* 0 = continuous */
    int64_t on_ms;       /* active periods of each period */
    int64_t onset_ms;    /* period of the last onset */
    double hold[2];      /* STUCK kinds: the readings frozen at the onset, per lane */
    double lag_degc;     /* TC_DETACHED: the detached junction's temperature [degC] */
    double enc_lost_acc; /* ENCODER_LOST: missed edges not yet taken off [counts] */
} plant_fault_slot_t;

/* Fault effects on the physics of the current period, from the active faults (private). */
typedef struct {
    int heater[PLANT_N_CHAMBERS]; /* -1 duty, 0 failed open, 1 welded on */
    bool motor_open;
    double motor_R_ohm, motor_kt_N_m_A, motor_ke_V_s_rad,
        motor_Ril_V;        /* [ohm, N m/A, V s/rad, V] */
    double load_torque_N_m; /* extra Coulomb-like load [N m] */
    double slip_torque_N_m; /* largest torque the coupling carries; INFINITY = no slip */
    double imb_kg_m2;       /* imbalance moment in effect [kg m^2] */
    double spring_gain[PLANT_N_SPRINGS]; /* 1 intact, 0 broken [-] */
    double clearance_m;                  /* contact clearance in effect [m] */
} plant_fault_effects_t;

typedef struct {
    /* public, read-only for callers */
    plant_params_t p; /* copy of the parameters given to plant_init */
    plant_truth_t truth;
    /* private */
    double x[PLANT_NX];          /* integrated state, layout PLANT_X_* */
    bool initialised;            /* plant_init succeeded */
    int substeps;                /* physics sub-steps per 1 ms */
    double dt_s;                 /* physics step [s] */
    bool speed_prescribed;       /* open-loop speed drive active */
    double omega_dot_cmd_rad_s2; /* prescribed acceleration [rad/s^2] */
    bool air_prescribed[PLANT_N_CHAMBERS];
    double ambient_degc;                                            /* ambient now [degC] */
    double heater_line_W[PLANT_N_CHAMBERS][PLANT_HEATER_DELAY_MAX]; /* delay line [W] */
    int heater_line_len;                                            /* delay in 1 ms samples */
    int heater_line_pos;                                            /* ring position */
    double heater_now_W[PLANT_N_CHAMBERS]; /* delayed power held during the period [W] */
    bool heater_cut[PLANT_N_CHAMBERS];     /* heater supply off (plant_set_heater_power) */
    double motor_v_cmd_V;                  /* held voltage command [V] */
    double C[4][4];                        /* damping matrix (25 degC magnets) */
    double Minv[4];                        /* inverse of diag(M) */
    double cphi[3], sphi[3];               /* cos, sin of phi_u, phi1, phi2 */
    double kK_const;                       /* kK without the upper-bearing terms [N m/rad] */
    double J_kg_m2;                        /* shaft inertia for the motor model [kg m^2] */
    double inv_J, inv_L, inv_Tc_omega;     /* 1/J, 1/motor_L_H, 1/motor_Tc_omega_rad_s */
    double inv_Ip, inv_Jm;                 /* 1/Ip_kg_m2, 1/motor_J_extra_kg_m2 (0 if none) */
    double motor_kl_V_A;                   /* current-limit gain L / motor_ilim_tau_s [V/A] */
    double C_ch_J_K;                       /* chamber heat capacity [J/K] */
    double tau_spring_s;                   /* spring thermal time constant [s] */
    double inv_tau_spring, inv_tc_tau, inv_mag_tau; /* reciprocals of the lags [1/s] */
    double inv_C_ch;                                /* 1 / chamber heat capacity [K/J] */
    double inv_r;                                   /* 1 / coil radius [1/m] */
    plant_sma_const_t sma_k;                        /* SMA backbone constants */
    uint64_t rng[4];                                /* xoshiro256** state */
    bool gauss_have;                                /* Box-Muller spare available */
    double gauss_next;                              /* Box-Muller spare */
    uint64_t rng_current[4]; /* current-sense noise, a stream of its own (the six draws per
                              * sample of the other sensors keep their sequence) */
    bool gauss_current_have;
    double gauss_current_next;
    bool contact_in_period;
    double contact_max_in_period_N;
    uint64_t contact_steps;     /* sub-steps in contact since init */
    uint64_t steps;             /* physics sub-steps since init */
    bool exact_transcendentals; /* tests: every evaluation with libm, no increments */
    /* fault injection (fault.h) */
    plant_fault_slot_t fault[PLANT_MAX_FAULTS];
    int n_faults_used;        /* slots in use */
    plant_fault_effects_t fx; /* effects on the physics of this period */
    uint64_t fault_active;    /* kinds active in this period (bit per kind) */
    uint64_t fault_rng[4];    /* xoshiro256** stream of the random faults */
    bool fault_gauss_have;
    double fault_gauss_next;
    int64_t enc_prev_count; /* true encoder count of the last sample [counts] */
    int64_t enc_offset;     /* reported - true encoder count [counts] */
    bool enc_have_prev;
    plant_sensors_t last_y; /* last sensor sample given out (STUCK kinds) */
    plant_fault_event_t events[PLANT_FAULT_EVENT_QUEUE]; /* onsets/ends not yet read */
    int n_events, event_head;
    uint64_t event_seq;
    uint64_t events_dropped; /* records lost to a full queue (grows) */
    int error;               /* sticky error code, 0 = fine */
    char error_msg[PLANT_ERR_MSG_SIZE];
} plant_t;

/*
 * Initialise *pl with a copy of *p (which must pass plant_params_validate; on failure the
 * plant is put into the sticky error state and plant_last_error() says why). The air,
 * springs, magnets and thermocouples start at initial_temp_degc; the rotor starts at rest at
 * the static equilibrium of the linearised model; SMA hysteretic forces start at 0; the motor
 * is driven by the actuators (plant_prescribe_speed switches to an open-loop speed drive).
 * seed selects the noise sequence.
 */
void plant_init(plant_t *pl, const plant_params_t *p, double initial_temp_degc, uint64_t seed);

/*
 * Advance by 1 ms with actuators *u held (u may be NULL in fully prescribed runs: 0 V, 0 duty),
 * then sample the sensors into *y (may be NULL). Returns 0, or PLANT_ENONFINITE (sticky) /
 * PLANT_EINVAL (plant not initialised correctly).
 */
int plant_step_1ms(plant_t *pl, const plant_actuators_t *u, plant_sensors_t *y);

/* Message for the sticky error ("" if none), e.g. "non-finite beta_dot at t = 1.2345 s". */
const char *plant_last_error(const plant_t *pl);

/** Name of state vector entry `index` (0 <= index < PLANT_NX), as in error messages and the
 *  runner's --linearise header; "?" out of range. */
const char *plant_state_name(int index);

/* Ground truth of the last step. */
const plant_truth_t *plant_truth(const plant_t *pl);

/* Open-loop speed drive (the paper's simulations): from now on the shaft speed is omega_rad_s
 * and changes at omega_dot_rad_s2 (constant until the next call; the omega_dot terms of the
 * forcing use it). The motor electrical state is frozen. plant_release_speed() hands the
 * shaft back to the motor model at its current speed. */
void plant_prescribe_speed(plant_t *pl, double omega_rad_s, double omega_dot_rad_s2);
void plant_release_speed(plant_t *pl);

/* Open-loop air temperature: chamber `chamber` (PLANT_CHAMBER_A/B) air is held at temp_degc
 * (heaters ignored); pass NAN to hand it back to the heater/chamber model. */
void plant_prescribe_air(plant_t *pl, int chamber, double temp_degc);

/* Ambient temperature for the chamber losses from now on (drift scenarios) [degC]. */
void plant_set_ambient(plant_t *pl, double temp_degc);

/* Heater supply of chamber `chamber` (the controller's heater-power enable output, CTRL_HEATER
 * PowerEnableA/B): false cuts that heater's power whatever its duty (power already in the
 * transport delay still arrives); held until changed; true after plant_init. */
void plant_set_heater_power(plant_t *pl, int chamber, bool on);

/* Overwrite the mechanical state (release tests): q = {alpha, beta, x, y}, qd their rates.
 * Either pointer may be NULL (leaves that part). */
void plant_set_mech_state(plant_t *pl, const double q[4], const double qd[4]);

/* Jacobian d(dx/dt)/dx of the whole state vector (layout PLANT_X_*) at the current state,
 * actuators off, by central differences. For modal analysis: the block of q, qd (and the
 * SMA hysteretic forces z for the SMA law) gives the linearised modes about this state. */
void plant_jacobian(const plant_t *pl, double J[PLANT_NX][PLANT_NX]);

/* Mechanical energy [J] for tests: kinetic + linear K + cubic PMB (eccentricities ignored)
 * + PLANT_SPRING_LINEAR springs. Exact for a conservative config (no damping, forcing,
 * contact, constant speed, linear springs). */
double plant_mech_energy_J(const plant_t *pl);

/* ---- fault injection (hil_plant/fault.h: kinds, spec syntax, time pattern) ---------------- */

/* Add a fault (checked with plant_fault_check). Its time pattern runs in simulated time; a
 * start_s in the past starts it at the next step. Returns its slot id (>= 0), PLANT_EINVAL
 * (bad fault, message in err) or PLANT_ENOENT (all PLANT_MAX_FAULTS slots in use). */
int plant_fault_inject(plant_t *pl, const plant_fault_t *f, char *err, size_t err_size);

/* Remove the fault of slot id (id < 0: every fault); an active one ends now (recorded as an
 * event). The stuck encoder count keeps the counts it lost. Returns 0 or PLANT_EINVAL. */
int plant_fault_clear(plant_t *pl, int id);

/* Move up to cap onset/end records, oldest first, into out; returns how many. Records that
 * did not fit the queue are counted in pl->events_dropped. */
size_t plant_fault_events(plant_t *pl, plant_fault_event_t *out, size_t cap);

/* What the bus faults active in the current period ask of the plant's bus node. */
void plant_fault_bus(const plant_t *pl, plant_bus_fault_t *out);

/* One draw of the fault stream: true with probability fraction (BUS_LOSS frame drops). */
bool plant_fault_bus_drop(plant_t *pl, double fraction);

#ifdef __cplusplus
}
#endif

#endif /* HIL_PLANT_PLANT_H */
