/*
 * hil_plant spring module: the four-spring geometry with clamping shear (paper eqs. 16-17),
 * the steel law and the reduced hysteretic SMA law. Pure functions, no state of their own;
 * the SMA hysteretic force z is a state the caller integrates (plant.c does it in its RK4).
 */
#ifndef HIL_PLANT_SPRING_H
#define HIL_PLANT_SPRING_H

#include "hil_plant/plant.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Shear coefficient cs(h) of eq. 16 for deformed length h_m and coil radius r_m [-]. */
double plant_spring_cs(double h_m, double r_m);

/* Geometry of spring `face` (PLANT_SPRING_*) for housing displacement (x, y) and velocity
 * (xd, yd): deformed length h [m], its rate hd [m/s], clamping angle phi0 [rad] and the
 * unit vectors of the local axial (ax, ay) and lateral (lx, ly) directions in housing
 * coordinates. The local axial direction is the one in which housing motion stretches the
 * spring (for the -X spring: +x); local coordinates are s = hp + a.d, w = l.d, and
 * h = sqrt(s^2 + w^2), phi0 = atan(w / s) as in the paper for the -X spring. */
typedef struct {
    double h_m;
    double hd_m_s;
    double phi0_rad;
    double ax, ay; /* local axial unit vector (stretching direction) [-] */
    double lx, ly; /* local lateral unit vector [-] */
    double cphi;   /* cos(phi0) = s / h [-] */
    double sphi;   /* sin(phi0) = w / h [-] */
} plant_spring_geom_t;

void plant_spring_geometry(int face, double hp_m, double x_m, double y_m, double xd_m_s,
                           double yd_m_s, plant_spring_geom_t *g);

/* Force of one spring on the housing [N] (eq. 17) from its geometry and axial tension N:
 * shear S = phi0 N cs(h). */
void plant_spring_force(const plant_spring_geom_t *g, double r_m, double N_N, double *fx_N,
                        double *fy_N);

/* Steel axial tension [N] at deflection u = h - h0: Ft0 + Kt u for u >= 0, Ft0 + Ksolid u
 * below (coils closed). */
double plant_steel_tension(const plant_params_t *p, double u_m);

/* Temperature-scheduled SMA coefficients (see plant_params_t). */
typedef struct {
    double F0_N;      /* backbone force at u0 [N] */
    double kb_N_m;    /* backbone slope at u0 [N/m] */
    double kh_N_m;    /* hysteretic initial stiffness [N/m] */
    double zs_N;      /* hysteretic saturation force [N] */
    double zs2_N;     /* wide hysteretic element strength [N] (its force is zs2 y) */
    double ksoft_N_m; /* lossless softening stiffness at u0 [N/m] */
    double kinf_N_m;  /* backbone Nb = kinf u + D (1 - exp(-u / lambda)) [N/m] */
    double D_N;       /* [N] */
} plant_sma_coef_t;

void plant_sma_coef(const plant_params_t *p, double T_degc, plant_sma_coef_t *c);

/* SMA backbone tension Nb(u) [N], the law's lossless part: kinf u + D (1 - exp(-u / lambda))
 * plus the softening ksoft d / sqrt(1 + (d / usoft)^2), d = u - u0; total tension is
 * Nb + z + zs2 y. */
double plant_sma_backbone(const plant_params_t *p, const plant_sma_coef_t *c, double u_m);

/* Rate of the hysteretic force dz/dt [N/s] for deflection rate ud [m/s]. */
double plant_sma_zdot(const plant_params_t *p, const plant_sma_coef_t *c, double z_N,
                      double ud_m_s);

/* Rate of the wide element's state dy/dt [1/s] (|y| <= 1, force zs2 y) for deflection rate
 * ud [m/s]. */
double plant_sma_y2dot(const plant_params_t *p, double y, double ud_m_s);

/* Small-motion lateral stiffness of the four springs [N/m] at the equilibrium (x = y = 0),
 * eq. 18: 2 [K + F0/hp (1 + cs(hp))], with K the axial tangent stiffness and F0 the tension
 * at hp (SMA: backbone plus the instantaneous hysteretic stiffnesses kh + zs2 / uy2, at
 * T_degc). */
double plant_spring_lateral_stiffness(const plant_params_t *p, double T_degc);

/* ---- complex modulus of the SMA law (the paper's Fig. 3 measurement) --------------------- */

typedef struct {
    double Fs0_N;    /* mean force over the last cycle [N] */
    double ks_N_m;   /* storage stiffness: in-phase first harmonic / A [N/m] */
    double kl_N_m;   /* loss stiffness: quadrature first harmonic / A [N/m] */
    double eta;      /* loss factor kl / ks [-] */
    double energy_J; /* energy dissipated over the last cycle (loop area) [J] */
} plant_sma_modulus_t;

/*
 * Drive the SMA law at constant temperature T_degc with u(t) = sma_u0_m + A sin(2 pi f t),
 * integrating z and y with RK4 at the plant's physics_dt_s for `cycles` cycles (>= 2; z and y start
 * at 0), and evaluate the last cycle. If loop_u/loop_N are non-NULL, up to loop_cap samples of
 * the last cycle (deflection [m], tension [N]) are written and *loop_n set. Returns 0 or
 * PLANT_EINVAL.
 */
int plant_sma_complex_modulus(const plant_params_t *p, double T_degc, double A_m, double f_hz,
                              int cycles, plant_sma_modulus_t *out, double *loop_u, double *loop_N,
                              size_t loop_cap, size_t *loop_n);

#ifdef __cplusplus
}
#endif

#endif /* HIL_PLANT_SPRING_H */
