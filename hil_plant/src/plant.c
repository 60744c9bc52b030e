/* The plant: 4-DOF rotor/housing dynamics (eq. 21), springs, motor, chambers, sensors.
 * One state vector, one derivative function, classic RK4 at physics_dt_s. */
#include "fault_impl.h"
#include "hil_plant/plant.h"
#include "hil_plant/rng.h"
#include "hil_plant/spring.h"
#include "spring_impl.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* Held inputs and derived constants for one derivative evaluation. */
typedef struct {
    double v_cmd_V; /* clamped to the supply */
    double heater_W[PLANT_N_CHAMBERS];
} inputs_t;

/* Everything a derivative evaluation computes besides dx (for truth and sensors). */
typedef struct {
    double qdd[4];
    double omega_dot;
    double v_eff_V;
    double tension_N[PLANT_N_SPRINGS];
    double fx_N[PLANT_N_SPRINGS];
    double fy_N[PLANT_N_SPRINGS];
    double defl_m[PLANT_N_SPRINGS];
    double z2_N[PLANT_N_SPRINGS]; /* SMA wide-element force zs2 y */
    double rel_a[2], rel_b[2];
    double fn_N[2];
    bool contact;
    double mag_scale;
} aux_t;

static const int SPRING_CHAMBER[PLANT_N_SPRINGS] = {
    [PLANT_SPRING_NEG_X] = PLANT_CHAMBER_B,
    [PLANT_SPRING_POS_X] = PLANT_CHAMBER_A,
    [PLANT_SPRING_NEG_Y] = PLANT_CHAMBER_B,
    [PLANT_SPRING_POS_Y] = PLANT_CHAMBER_A,
};

static const char *const STATE_NAMES[PLANT_NX] = {
    "alpha",
    "beta",
    "x",
    "y",
    "alpha_dot",
    "beta_dot",
    "x_dot",
    "y_dot",
    "theta",
    "omega",
    "motor_current",
    "air_temp_a",
    "air_temp_b",
    "spring_temp_neg_x",
    "spring_temp_pos_x",
    "spring_temp_neg_y",
    "spring_temp_pos_y",
    "magnet_temp",
    "sma_z_neg_x",
    "sma_z_pos_x",
    "sma_z_neg_y",
    "sma_z_pos_y",
    "thermocouple_a",
    "thermocouple_b",
    "sma_y2_neg_x",
    "sma_y2_pos_x",
    "sma_y2_neg_y",
    "sma_y2_pos_y",
    "motor_slip",
};

const char *plant_state_name(int index)
{
    return (index >= 0 && index < PLANT_NX) ? STATE_NAMES[index] : "?";
}

static double clamp(double v, double lo, double hi)
{
    return v < lo ? lo : (v > hi ? hi : v);
}

static double magnet_scale(const plant_params_t *p, double T_mag)
{
    const double s = 1.0 - p->mag_remanence_coef_1_K * (T_mag - p->mag_ref_degc);
    return s * s;
}

/* Contact at one bearing. (xr, yr) relative displacement, (vx, vy) its rate; returns the
 * radial force and adds the force on the rotor into *fx, *fy and the shaft torque. */
static double contact_force(const plant_params_t *p, double cl, double xr, double yr, double vx,
                            double vy, double omega, double *fx, double *fy, double *torque)
{
    const double r2 = xr * xr + yr * yr;
    if (r2 <= cl * cl) {
        *fx = 0.0;
        *fy = 0.0;
        return 0.0;
    }
    const double r = sqrt(r2);
    const double nx = xr / r, ny = yr / r;
    const double vn = vx * nx + vy * ny;
    double fn = p->contact_k_N_m * (r - cl) + p->contact_c_N_s_m * vn;
    if (fn < 0.0) {
        fn = 0.0;
    }
    const double tx = -ny, ty = nx;
    const double vt = vx * tx + vy * ty + omega * p->shaft_radius_m;
    const double ft = -p->contact_mu * fn * tanh(vt / p->contact_v_eps_m_s);
    *fx = -fn * nx + ft * tx;
    *fy = -fn * ny + ft * ty;
    *torque += p->shaft_radius_m * ft;
    return fn;
}

#if defined(__GNUC__)
#define ALWAYS_INLINE inline __attribute__((always_inline))
#else
#define ALWAYS_INLINE inline
#endif

/*
 * Transcendental values of one state that the evaluations after it reuse. RK4 stages and
 * consecutive sub-steps differ from it by small increments, so their transcendental
 * functions follow from it by the addition theorems
 *   cos/sin(a + d) = cos a + (cos a (cos d - 1) - sin a sin d), sin a + (...),
 *   exp(a + d) = exp(a) + exp(a) expm1(d),
 *   atan(w/s) - atan(w0/s0) = atan((dw s0 - ds w0) / (s s0 + w w0)),
 * with the small-argument functions of d as Taylor series truncated far below the rounding
 * error (the bounds below; a larger increment falls back to libm). The reference is the first
 * RK4 stage of each sub-step; that of the first sub-step of every 1 ms period comes from libm,
 * so the rounding of at most ten chained increments is all that accumulates (~1e-15
 * relative).
 */
/* The springs are computed in pairs (-X, +X) and (-Y, +Y), one pair per two-lane vector
 * (GCC vector extension; SSE2 on x86-64, plain scalar code elsewhere). */
typedef double v2 __attribute__((vector_size(16)));
typedef long long v2m __attribute__((vector_size(16))); /* lane masks of comparisons */

typedef struct {
    double theta, ct, st;
    v2 s[2], w[2], phi[2], arg_cs[2], e_cs[2], arg_bb[2], e_bb[2]; /* per spring pair */
} stage_ref_t;

/* Truncation of the series below, relative to the functions they update (so against the
 * 1.1e-16 rounding unit): |d| <= 1/16 for the sine and cosine (next terms d^11/11! < 2e-21,
 * d^10/10! < 3e-19), |d| <= 1/128 for expm1 (d^7/7! < 2.7e-19) and atan (e^9/9 < 2e-20). */
#define SINCOS_SMALL (1.0 / 16.0)
#define INCR_SMALL   (1.0 / 128.0)

/* deriv_impl modes */
enum {
    DV_AUX = 1,   /* fill aux_t (truth, contact) */
    DV_INCR = 2,  /* transcendental values by increments from *ref (else libm) */
    DV_STORE = 4, /* this state's transcendental values become *ref */
};

static inline void sincos_small(double d, double *sin_d, double *cosm1_d)
{
    const double z = d * d;
    *sin_d = d + d * z * (-1.0 / 6.0 + z * (1.0 / 120.0 + z * (-1.0 / 5040.0 + z / 362880.0)));
    *cosm1_d = z * (-0.5 + z * (1.0 / 24.0 + z * (-1.0 / 720.0 + z * (1.0 / 40320.0))));
}

static inline v2 expm1_small(v2 d)
{
    return d * (1.0 + d * (0.5 + d * (1.0 / 6.0 +
                                      d * (1.0 / 24.0 + d * (1.0 / 120.0 + d * (1.0 / 720.0))))));
}

static inline v2 atan_small(v2 e)
{
    const v2 z = e * e;
    return e + e * z * (-1.0 / 3.0 + z * (1.0 / 5.0 + z * (-1.0 / 7.0)));
}

static inline v2 v2_sqrt(v2 a)
{
    return (v2){sqrt(a[0]), sqrt(a[1])};
}

/* lanes of a where m is set, else of b */
static inline v2 v2_select(v2m m, v2 a, v2 b)
{
    return (v2)(((v2m)a & m) | ((v2m)b & ~m));
}

static inline v2 v2_abs(v2 a)
{
    return (v2)((v2m)a & (v2m){INT64_MAX, INT64_MAX});
}

static inline double v2_max(v2 a)
{
    return a[0] > a[1] ? a[0] : a[1];
}

/* SMA coefficients of both lanes (sp_sma_coef, lane by lane) */
typedef struct {
    v2 kh, zs, zs2, kinf, D, ksoft;
} sma_v2_t;

static inline void sma_coef_v2(const sp_sma_k_t *k, v2 T, sma_v2_t *c)
{
    plant_sma_coef_t c0, c1;
    sp_sma_coef(k, T[0], &c0);
    sp_sma_coef(k, T[1], &c1);
    c->kh = (v2){c0.kh_N_m, c1.kh_N_m};
    c->zs = (v2){c0.zs_N, c1.zs_N};
    c->zs2 = (v2){c0.zs2_N, c1.zs2_N};
    c->kinf = (v2){c0.kinf_N_m, c1.kinf_N_m};
    c->D = (v2){c0.D_N, c1.D_N};
    c->ksoft = (v2){c0.ksoft_N_m, c1.ksoft_N_m};
}

/* r^n of both lanes: sp_bw_pow, with the exponents of the built-in SMA law (0.5, 2) in
 * vector form */
static inline v2 bw_pow_v2(int mode, double n, v2 r)
{
    if (mode == 1) {
        return v2_sqrt(r);
    }
    if (mode == 3) {
        return r * r;
    }
    return (v2){sp_bw_pow(mode, n, r[0]), sp_bw_pow(mode, n, r[1])};
}

/* beta sgn(a b) + 1 - beta of both lanes */
static inline v2 bw_fac_v2(const sp_sma_k_t *k, v2 ab)
{
    return v2_select(
        ab > 0.0, (v2){k->bw_fac[2], k->bw_fac[2]},
        v2_select(ab < 0.0, (v2){k->bw_fac[0], k->bw_fac[0]}, (v2){k->bw_fac[1], k->bw_fac[1]}));
}

/* SMA tension (sp_sma_backbone_e + z + zs2 y), dz/dt (sp_sma_zdot) and dy/dt (sp_sma_y2dot)
 * of both lanes */
static inline v2 sma_v2(const sp_sma_k_t *k, const sma_v2_t *c, v2 u, v2 E, v2 z, v2 y, v2 ud,
                        v2 *zdot, v2 *ydot)
{
    const v2 N_lin = (c->kinf + c->D * k->inv_lam) * u;
    const v2 N_exp = c->kinf * u + c->D * (1.0 - E);
    v2 Nb = v2_select(u < 0.0, N_lin, N_exp);
    if (k->soft) { /* sp_sma_soft */
        const v2 d = u - k->u0, r = d * k->inv_usoft;
        Nb += c->ksoft * d / v2_sqrt(1.0 + r * r);
    }
    const v2 N = Nb + z + c->zs2 * y;
    const v2 rn = bw_pow_v2(k->bw_mode, k->bw_n, v2_abs(z) / c->zs);
    *zdot = c->kh * ud * (1.0 - rn * bw_fac_v2(k, z * ud));
    const v2 rn2 = bw_pow_v2(k->bw2_mode, k->bw2_n, v2_abs(y));
    *ydot = k->inv_uy2 * ud * (1.0 - rn2 * bw_fac_v2(k, y * ud));
    return N;
}

/* The four springs (eqs. 16-17 and the spring laws), in the pairs (-X, +X) and (-Y, +Y), in
 * three passes: geometry, then the transcendental functions (libm on the first RK4 stage of a
 * period, with nothing else live across the calls; increments from the reference on the
 * others), then the laws and forces. Local stretching coordinate s = hp + X, lateral w = W,
 * with X = {x, -x}, W = {y, y} for the X pair and X = {y, -y}, W = {x, x} for the Y pair (the
 * unit vectors of plant_spring_geometry, written out). */
static ALWAYS_INLINE void springs(const plant_t *restrict pl, const double *restrict x,
                                  double *restrict dx, aux_t *restrict a, stage_ref_t *restrict ref,
                                  const int mode, double *fsx, double *fsy)
{
    const bool full = (mode & DV_AUX) != 0;
    const plant_params_t *p = &pl->p;
    const sp_sma_k_t *k = &pl->sma_k;
    const bool sma = (p->spring_model == PLANT_SPRING_SMA);
    const double hx = x[2], hy = x[3], hxd = x[6], hyd = x[7];
    const v2 X[2] = {{hx, -hx}, {hy, -hy}}, W[2] = {{hy, hy}, {hx, hx}};
    const v2 Xd[2] = {{hxd, -hxd}, {hyd, -hyd}}, Wd[2] = {{hyd, hyd}, {hxd, hxd}};
    const double hp = p->spring_hp_m, h0 = p->spring_h0_m, inv_r = pl->inv_r;
    v2 sv[2], cphi[2], sphi[2], hd[2], hr[2], u[2], arg_cs[2], arg_bb[2];
    for (int j = 0; j < 2; j++) {
        const v2 s = hp + X[j], w = W[j];
        const v2 h = v2_sqrt(s * s + w * w);
        const v2 ih = 1.0 / h;
        sv[j] = s;
        hd[j] = (s * Xd[j] + w * Wd[j]) * ih;
        cphi[j] = s * ih;
        sphi[j] = w * ih;
        hr[j] = h * inv_r;
        arg_cs[j] = 0.80 * hr[j];
        u[j] = h - h0;
        arg_bb[j] = -u[j] * k->inv_lam; /* sp_sma_backbone_arg */
    }
    v2 phi[2], e_cs[2], e_bb[2];
    bool exact = !(mode & DV_INCR) || pl->exact_transcendentals;
    if (!exact) {
        v2 d_cs[2], d_bb[2], e[2];
        double m = 0.0;
        for (int j = 0; j < 2; j++) {
            const v2 s0 = ref->s[j], w0 = ref->w[j];
            d_cs[j] = arg_cs[j] - ref->arg_cs[j];
            d_bb[j] = sma ? arg_bb[j] - ref->arg_bb[j] : (v2){0.0, 0.0};
            /* tangent of the change of the clamping angle */
            e[j] = ((W[j] - w0) * s0 - (sv[j] - s0) * w0) / (sv[j] * s0 + W[j] * w0);
            const double mj = v2_max(v2_abs(d_cs[j]) + v2_abs(d_bb[j]) + v2_abs(e[j]));
            m = mj > m ? mj : m;
        }
        if (m <= INCR_SMALL) {
            for (int j = 0; j < 2; j++) {
                phi[j] = ref->phi[j] + atan_small(e[j]);
                e_cs[j] = ref->e_cs[j] + ref->e_cs[j] * expm1_small(d_cs[j]);
                e_bb[j] = ref->e_bb[j] + ref->e_bb[j] * expm1_small(d_bb[j]);
            }
        } else {
            exact = true;
        }
    }
    if (exact) {
        for (int j = 0; j < 2; j++) {
            for (int l = 0; l < 2; l++) {
                phi[j][l] = atan(W[j][l] / sv[j][l]);
                e_cs[j][l] = exp(arg_cs[j][l]);
                e_bb[j][l] = sma ? exp(arg_bb[j][l]) : 0.0;
            }
        }
    }
    if (mode & DV_STORE) {
        for (int j = 0; j < 2; j++) {
            ref->s[j] = sv[j];
            ref->w[j] = W[j];
            ref->phi[j] = phi[j];
            ref->arg_cs[j] = arg_cs[j];
            ref->e_cs[j] = e_cs[j];
            ref->arg_bb[j] = arg_bb[j];
            ref->e_bb[j] = e_bb[j];
        }
    }
    /* laws: the SMA coefficients of the Y pair are those of the X pair when the two springs
     * of each chamber have the same temperature (same start, same equation: the usual case) */
    v2 N[2], fa[2], fl[2];
    if (sma) {
        const v2 T[2] = {{x[PLANT_X_TSPRING], x[PLANT_X_TSPRING + 1]},
                         {x[PLANT_X_TSPRING + 2], x[PLANT_X_TSPRING + 3]}};
        const v2 z[2] = {{x[PLANT_X_Z], x[PLANT_X_Z + 1]}, {x[PLANT_X_Z + 2], x[PLANT_X_Z + 3]}};
        const v2 y[2] = {{x[PLANT_X_Y2], x[PLANT_X_Y2 + 1]},
                         {x[PLANT_X_Y2 + 2], x[PLANT_X_Y2 + 3]}};
        sma_v2_t c[2];
        sma_coef_v2(k, T[0], &c[0]);
        if (T[1][0] == T[0][0] && T[1][1] == T[0][1]) {
            c[1] = c[0];
        } else {
            sma_coef_v2(k, T[1], &c[1]);
        }
        for (int j = 0; j < 2; j++) {
            v2 zd, yd;
            N[j] = sma_v2(k, &c[j], u[j], e_bb[j], z[j], y[j], hd[j], &zd, &yd);
            dx[PLANT_X_Z + 2 * j] = zd[0];
            dx[PLANT_X_Z + 2 * j + 1] = zd[1];
            dx[PLANT_X_Y2 + 2 * j] = yd[0];
            dx[PLANT_X_Y2 + 2 * j + 1] = yd[1];
            if (full) {
                const v2 z2 = c[j].zs2 * y[j];
                a->z2_N[2 * j] = z2[0];
                a->z2_N[2 * j + 1] = z2[1];
            }
        }
    } else {
        for (int j = 0; j < 2; j++) {
            const v2 Nt = p->steel_Ft0_N + p->steel_Kt_N_m * u[j];      /* sp_steel_tension */
            const v2 Nc = p->steel_Ft0_N + p->spring_Ksolid_N_m * u[j]; /* coils closed */
            N[j] = v2_select(u[j] >= 0.0, Nt, Nc);
            dx[PLANT_X_Z + 2 * j] = 0.0;
            dx[PLANT_X_Z + 2 * j + 1] = 0.0;
            dx[PLANT_X_Y2 + 2 * j] = 0.0;
            dx[PLANT_X_Y2 + 2 * j + 1] = 0.0;
            if (full) {
                a->z2_N[2 * j] = 0.0;
                a->z2_N[2 * j + 1] = 0.0;
            }
        }
    }
    if (pl->fault_active & (1ull << PLANT_FAULT_SPRING_BROKEN)) { /* a broken spring: no force */
        for (int j = 0; j < 2; j++) {
            N[j] *= (v2){pl->fx.spring_gain[2 * j], pl->fx.spring_gain[2 * j + 1]};
        }
    }
    for (int j = 0; j < 2; j++) {
        /* eq. 17 (sp_force_local) with cs(h) (sp_cs_from_exp) */
        const v2 em1 = e_cs[j] - 1.0;
        const v2 cs = em1 / (0.55 * hr[j] * (e_cs[j] + 1.0) - em1);
        const v2 S = phi[j] * N[j] * cs;
        fa[j] = -(N[j] * cphi[j] - S * sphi[j]);
        fl[j] = -(N[j] * sphi[j] + S * cphi[j]);
    }
    /* housing frame: -X: (fa, fl), +X: (-fa, fl), -Y: (fl, fa), +Y: (fl, -fa) */
    const double fx[4] = {fa[0][0], -fa[0][1], fl[1][0], fl[1][1]};
    const double fy[4] = {fl[0][0], fl[0][1], fa[1][0], -fa[1][1]};
    *fsx = fx[0] + fx[1] + fx[2] + fx[3];
    *fsy = fy[0] + fy[1] + fy[2] + fy[3];
    if (full) {
        for (int i = 0; i < PLANT_N_SPRINGS; i++) {
            a->tension_N[i] = N[i / 2][i % 2];
            a->defl_m[i] = u[i / 2][i % 2];
            a->fx_N[i] = fx[i];
            a->fy_N[i] = fy[i];
        }
    }
}

/* dx/dt of the whole plant; mode: DV_* flags (DV_AUX: also everything *a holds). */
static ALWAYS_INLINE void deriv_impl(const plant_t *restrict pl, const inputs_t *restrict in,
                                     const double *restrict x, double *restrict dx,
                                     aux_t *restrict a, stage_ref_t *restrict ref, const int mode)
{
    const bool full = (mode & DV_AUX) != 0;
    const plant_params_t *p = &pl->p;
    const double al = x[0], be = x[1], hx = x[2], hy = x[3];
    const double ald = x[4], bed = x[5], hxd = x[6], hyd = x[7];
    const double om = x[PLANT_X_OMEGA];
    const double cur = x[PLANT_X_CURRENT];
    const double l1 = p->l1_m, l2 = p->l2_m;

    /* libm calls first, while little is live */
    const double theta = x[PLANT_X_THETA];
    double ct, st;
    const bool incr = (mode & DV_INCR) && !pl->exact_transcendentals;
    const double d_theta = incr ? theta - ref->theta : 0.0;
    if (incr && fabs(d_theta) <= SINCOS_SMALL) {
        double sd, cm;
        sincos_small(d_theta, &sd, &cm);
        ct = ref->ct + (ref->ct * cm - ref->st * sd);
        st = ref->st + (ref->st * cm + ref->ct * sd);
    } else {
        ct = cos(theta);
        st = sin(theta);
    }
    if (mode & DV_STORE) {
        ref->theta = theta;
        ref->ct = ct;
        ref->st = st;
    }
    const bool motor = !pl->speed_prescribed;
    const double th_om = motor ? tanh(om * pl->inv_Tc_omega) : 0.0;

    /* springs */
    double fsx = 0.0, fsy = 0.0;
    if (p->spring_model == PLANT_SPRING_LINEAR) {
        fsx = -p->linear_K_N_m * hx;
        fsy = -p->linear_K_N_m * hy;
        if (pl->fault_active & (1ull << PLANT_FAULT_SPRING_BROKEN)) { /* two springs per axis */
            const double *g = pl->fx.spring_gain;
            fsx *= 0.5 * (g[PLANT_SPRING_NEG_X] + g[PLANT_SPRING_POS_X]);
            fsy *= 0.5 * (g[PLANT_SPRING_NEG_Y] + g[PLANT_SPRING_POS_Y]);
        }
        for (int i = 0; i < PLANT_N_SPRINGS; i++) {
            dx[PLANT_X_Z + i] = 0.0;
            dx[PLANT_X_Y2 + i] = 0.0;
            if (full) {
                a->z2_N[i] = 0.0;
                a->tension_N[i] = 0.0;
                a->fx_N[i] = (i == 0) ? fsx : 0.0;
                a->fy_N[i] = (i == 0) ? fsy : 0.0;
                a->defl_m[i] = 0.0;
            }
        }
    } else {
        springs(pl, x, dx, a, ref, mode, &fsx, &fsy);
    }

    /* magnets of the upper bearing */
    const double s = magnet_scale(p, x[PLANT_X_TMAG]);
    const double k1 = p->k1_N_m, k2 = p->k2_N_m * s;
    const double kap1 = p->kappa1_N_m3, kap2 = p->kappa2_N_m3 * s;
    const double fz1 = p->fz1_N, fz2 = p->fz2_N * s;

    /* shaft angle terms: cos/sin(theta + phi) by rotation of one sincos */
    const double cu = ct * pl->cphi[0] - st * pl->sphi[0];
    const double su = st * pl->cphi[0] + ct * pl->sphi[0];
    const double c1 = ct * pl->cphi[1] - st * pl->sphi[1];
    const double s1 = st * pl->cphi[1] + ct * pl->sphi[1];
    const double c2 = ct * pl->cphi[2] - st * pl->sphi[2];
    const double s2 = st * pl->cphi[2] + ct * pl->sphi[2];
    const double e1 = p->e1_m, e2 = p->e2_m;

    /* relative shaft-bearing displacements (eq. 24-26) and their rates */
    const double xa = l1 * al + e1 * c1 - hx, ya = l1 * be + e1 * s1;
    const double xb = l2 * al + e2 * c2 - hx, yb = l2 * be + e2 * s2 - hy;
    const double ra = xa * xa + ya * ya, rb = xb * xb + yb * yb;

    /* contact (rare: the force routine only runs beyond the clearance) */
    const double cl = pl->fx.clearance_m; /* contact_clearance_m, or a rub fault's */
    const double cl2 = cl * cl;
    double torque_contact = 0.0, fna = 0.0, fnb = 0.0;
    double fca[2] = {0.0, 0.0}, fcb[2] = {0.0, 0.0};
    if (ra > cl2) {
        const double vxa = l1 * ald - e1 * s1 * om - hxd, vya = l1 * bed + e1 * c1 * om;
        fna = contact_force(p, cl, xa, ya, vxa, vya, om, &fca[0], &fca[1], &torque_contact);
    }
    if (rb > cl2) {
        const double vxb = l2 * ald - e2 * s2 * om - hxd, vyb = l2 * bed + e2 * c2 * om - hyd;
        fnb = contact_force(p, cl, xb, yb, vxb, vyb, om, &fcb[0], &fcb[1], &torque_contact);
    }

    /* shaft: prescribed speed or DC motor with H-bridge */
    double omd, curd, v_eff = 0.0;
    if (!motor) {
        omd = pl->omega_dot_cmd_rad_s2;
        curd = 0.0;
        dx[PLANT_X_SLIP] = 0.0;
    } else {
        /* the bridge: supply limit, and the chopper caps the voltage so that the current
         * returns to the limit within motor_ilim_tau_s */
        /* motor constants in effect: the parameters', or a shorted winding's (fault.h) */
        const plant_fault_effects_t *fe = &pl->fx;
        const double R = fe->motor_R_ohm, il = p->motor_ilim_A, kl = pl->motor_kl_V_A;
        /* a slipping coupling (fault.h): the motor side turns at om + slip, its own speed */
        const bool slip = fe->slip_torque_N_m < INFINITY && pl->inv_Jm > 0.0;
        const double om_m = slip ? om + x[PLANT_X_SLIP] : om;
        const double vs = p->motor_supply_V, emf = fe->motor_ke_V_s_rad * om_m;
        const double v_hi = emf + fe->motor_Ril_V + kl * (il - cur);
        const double v_lo = emf - fe->motor_Ril_V + kl * (-il - cur);
        v_eff = in->v_cmd_V;
        v_eff = v_eff < v_hi ? v_eff : v_hi;
        v_eff = v_eff > v_lo ? v_eff : v_lo;
        v_eff = clamp(v_eff, -vs, vs);
        curd = (v_eff - R * cur - emf) * pl->inv_L;
        double t_motor = fe->motor_kt_N_m_A * cur;
        if (fe->motor_open) { /* open armature: no current flows, whatever the bridge does */
            curd = 0.0;
            t_motor = 0.0;
        }
        if (!slip) { /* rigid coupling: motor and rotor are one body of inertia J */
            if (t_motor > fe->slip_torque_N_m) { /* slip with no motor inertia: torque cap */
                t_motor = fe->slip_torque_N_m;
            } else if (t_motor < -fe->slip_torque_N_m) {
                t_motor = -fe->slip_torque_N_m;
            }
            omd = (t_motor - p->motor_b_N_m_s * om - p->motor_Tc_N_m * th_om + torque_contact) *
                  pl->inv_J;
            if (fe->load_torque_N_m != 0.0) { /* extra load / jam, Coulomb-like */
                omd -= fe->load_torque_N_m * th_om * pl->inv_J;
            }
            dx[PLANT_X_SLIP] = 0.0;
        } else {
            /* slipping coupling: a friction torque Ts tanh(slip / w_s) joins the motor side
             * (motor_J_extra_kg_m2) to the rotor (Ip_kg_m2), which carries the drag, the
             * load and the contact; w_s keeps the slip ODE within RK4's stable range at the
             * physics step (decay rate Ts/w_s (1/Jm + 1/Ip) <= 1/dt), at least 0.01 rad/s */
            const double ts = fe->slip_torque_N_m;
            const double ws = fmax(0.01, ts * (pl->inv_Jm + pl->inv_Ip) * pl->dt_s);
            const double tc = ts * tanh(x[PLANT_X_SLIP] / ws);
            omd = (tc - p->motor_b_N_m_s * om - (p->motor_Tc_N_m + fe->load_torque_N_m) * th_om +
                   torque_contact) *
                  pl->inv_Ip;
            dx[PLANT_X_SLIP] = (t_motor - tc) * pl->inv_Jm - omd;
        }
    }

    /* generalised forces: linear forcing (with omega_dot terms), cubic PMB, springs,
     * contact, minus stiffness, damping and gyroscopic terms */
    const double ui = pl->fx.imb_kg_m2, om2 = om * om; /* u_imb_kg_m2 (+ a mass loss) */
    const double kK = pl->kK_const + fz2 * l2 + k2 * l2 * l2;
    const double f[4] = {
        ui * (om2 * cu + omd * su) - (k1 * l1 + fz1) * e1 * c1 - (k2 * l2 + fz2) * e2 * c2 -
            kap1 * l1 * xa * ra - kap2 * l2 * xb * rb + l1 * fca[0] + l2 * fcb[0] -
            (kK * al + (-k1 * l1 - k2 * l2) * hx) - p->Ip_kg_m2 * om * bed,
        ui * (om2 * su - omd * cu) - (k1 * l1 + fz1) * e1 * s1 - (k2 * l2 + fz2) * e2 * s2 -
            kap1 * l1 * ya * ra - kap2 * l2 * yb * rb + l1 * fca[1] + l2 * fcb[1] -
            (kK * be - k2 * l2 * hy) + p->Ip_kg_m2 * om * ald,
        k1 * e1 * c1 + k2 * e2 * c2 + kap1 * xa * ra + kap2 * xb * rb + fsx - fca[0] - fcb[0] -
            ((-k1 * l1 - k2 * l2) * al + (p->kb1_N_m + k1 + k2) * hx),
        k2 * e2 * s2 + kap2 * yb * rb + fsy - fcb[1] - (-k2 * l2 * be + (p->kb2_N_m + k2) * hy),
    };
    /* C q' with the structural zeros of C skipped: K (and so C) couples only alpha-x and
     * beta-y (see stiffness()) */
    const double cq[4] = {
        pl->C[0][0] * ald + pl->C[0][2] * hxd,
        pl->C[1][1] * bed + pl->C[1][3] * hyd,
        pl->C[2][0] * ald + pl->C[2][2] * hxd,
        pl->C[3][1] * bed + pl->C[3][3] * hyd,
    };
    const double qd[4] = {ald, bed, hxd, hyd};
    for (int i = 0; i < 4; i++) {
        dx[PLANT_X_Q + i] = qd[i];
        dx[PLANT_X_QD + i] = (f[i] - cq[i]) * pl->Minv[i];
    }
    dx[PLANT_X_THETA] = om;
    dx[PLANT_X_OMEGA] = omd;
    dx[PLANT_X_CURRENT] = curd;

    /* thermal */
    for (int c = 0; c < PLANT_N_CHAMBERS; c++) {
        const double T = x[PLANT_X_AIR + c];
        dx[PLANT_X_AIR + c] =
            pl->air_prescribed[c]
                ? 0.0
                : (in->heater_W[c] - p->chamber_G_W_K * (T - pl->ambient_degc)) * pl->inv_C_ch;
        dx[PLANT_X_TC + c] = (T - x[PLANT_X_TC + c]) * pl->inv_tc_tau;
    }
    for (int i = 0; i < PLANT_N_SPRINGS; i++) {
        dx[PLANT_X_TSPRING + i] =
            (x[PLANT_X_AIR + SPRING_CHAMBER[i]] - x[PLANT_X_TSPRING + i]) * pl->inv_tau_spring;
    }
    dx[PLANT_X_TMAG] =
        (0.5 * (x[PLANT_X_AIR] + x[PLANT_X_AIR + 1]) - x[PLANT_X_TMAG]) * pl->inv_mag_tau;

    if (full) {
        for (int i = 0; i < 4; i++) {
            a->qdd[i] = dx[PLANT_X_QD + i];
        }
        a->omega_dot = omd;
        a->v_eff_V = v_eff;
        a->rel_a[0] = xa;
        a->rel_a[1] = ya;
        a->rel_b[0] = xb;
        a->rel_b[1] = yb;
        a->fn_N[0] = fna;
        a->fn_N[1] = fnb;
        a->contact = ra > cl2 || rb > cl2;
        a->mag_scale = s;
    }
}

/* dx/dt and the auxiliary outputs, all with libm (first RK4 stage of a period, truth,
 * Jacobian); the transcendental values go to *ref */
static void deriv(const plant_t *pl, const inputs_t *in, const double *x, double *dx, aux_t *a,
                  stage_ref_t *ref)
{
    deriv_impl(pl, in, x, dx, a, ref, DV_AUX | DV_STORE);
}

/* the same by increments from *ref, which then moves to x (first RK4 stage of the later
 * sub-steps) */
static void deriv_next(const plant_t *pl, const inputs_t *in, const double *x, double *dx, aux_t *a,
                       stage_ref_t *ref)
{
    deriv_impl(pl, in, x, dx, a, ref, DV_AUX | DV_INCR | DV_STORE);
}

/* dx/dt only, by increments from *ref (RK4 stages 2-4) */
static void deriv_stage(const plant_t *pl, const inputs_t *in, const double *x, double *dx,
                        stage_ref_t *ref)
{
    deriv_impl(pl, in, x, dx, NULL, ref, DV_INCR);
}

static void fill_truth(plant_t *pl, const aux_t *a);

static void set_error(plant_t *pl, int code, const char *msg)
{
    pl->error = code;
    snprintf(pl->error_msg, sizeof pl->error_msg, "%s", msg);
}

/* Solve A x = b (4x4) by Gaussian elimination with partial pivoting; false if singular. */
static bool solve4(double A[4][4], double b[4], double out[4])
{
    for (int c = 0; c < 4; c++) {
        int piv = c;
        for (int r = c + 1; r < 4; r++) {
            if (fabs(A[r][c]) > fabs(A[piv][c])) {
                piv = r;
            }
        }
        if (fabs(A[piv][c]) < 1e-300) {
            return false;
        }
        if (piv != c) {
            for (int k = 0; k < 4; k++) {
                const double t = A[c][k];
                A[c][k] = A[piv][k];
                A[piv][k] = t;
            }
            const double t = b[c];
            b[c] = b[piv];
            b[piv] = t;
        }
        for (int r = c + 1; r < 4; r++) {
            const double m = A[r][c] / A[c][c];
            for (int k = c; k < 4; k++) {
                A[r][k] -= m * A[c][k];
            }
            b[r] -= m * b[c];
        }
    }
    for (int r = 3; r >= 0; r--) {
        double s = b[r];
        for (int k = r + 1; k < 4; k++) {
            s -= A[r][k] * out[k];
        }
        out[r] = s / A[r][r];
    }
    return true;
}

/* Linear stiffness matrix K of eq. 21 with magnet scale s. */
static void stiffness(const plant_params_t *p, double s, double K[4][4])
{
    const double l1 = p->l1_m, l2 = p->l2_m, k1 = p->k1_N_m, k2 = p->k2_N_m * s;
    const double kK = p->kc_N_m_rad - p->lg_m * p->mr_kg * p->g_m_s2 + p->fz1_N * l1 +
                      p->fz2_N * s * l2 + k1 * l1 * l1 + k2 * l2 * l2;
    memset(K, 0, 16 * sizeof(double));
    K[0][0] = kK;
    K[1][1] = kK;
    K[0][2] = K[2][0] = -k1 * l1 - k2 * l2;
    K[1][3] = K[3][1] = -k2 * l2;
    K[2][2] = p->kb1_N_m + k1 + k2;
    K[3][3] = p->kb2_N_m + k2;
}

void plant_init(plant_t *pl, const plant_params_t *p, double initial_temp_degc, uint64_t seed)
{
    memset(pl, 0, sizeof(*pl));
    pl->p = *p;
    char err[PLANT_ERR_MSG_SIZE];
    if (plant_params_validate(p, err, sizeof err) != PLANT_OK) {
        set_error(pl, PLANT_EINVAL, err);
        return;
    }
    if (!isfinite(initial_temp_degc)) {
        set_error(pl, PLANT_EINVAL, "initial temperature not finite");
        return;
    }
    pl->substeps = (int)lround(1e-3 / p->physics_dt_s);
    pl->dt_s = p->physics_dt_s;
    sp_sma_k(p, &pl->sma_k);
    pl->ambient_degc = p->ambient_degc;
    pl->J_kg_m2 = p->Ip_kg_m2 + p->motor_J_extra_kg_m2;
    pl->inv_J = 1.0 / pl->J_kg_m2;
    pl->inv_Ip = 1.0 / p->Ip_kg_m2;
    pl->inv_Jm = p->motor_J_extra_kg_m2 > 0.0 ? 1.0 / p->motor_J_extra_kg_m2 : 0.0;
    pl->inv_L = 1.0 / p->motor_L_H;
    pl->inv_Tc_omega = 1.0 / p->motor_Tc_omega_rad_s;
    pl->motor_kl_V_A = p->motor_L_H / p->motor_ilim_tau_s;
    pl->C_ch_J_K = p->chamber_tau_s * p->chamber_G_W_K;
    pl->inv_C_ch = 1.0 / pl->C_ch_J_K;
    pl->inv_tc_tau = 1.0 / p->tc_tau_s;
    pl->inv_mag_tau = 1.0 / p->mag_tau_s;
    pl->inv_r = 1.0 / p->spring_r_m;
    pl->tau_spring_s =
        p->spring_rho_kg_m3 * p->spring_cp_J_kgK * p->spring_wire_c_m / (2.0 * p->spring_h_W_m2K);
    pl->inv_tau_spring = 1.0 / pl->tau_spring_s;
    pl->kK_const = p->kc_N_m_rad - p->lg_m * p->mr_kg * p->g_m_s2 + p->fz1_N * p->l1_m +
                   p->k1_N_m * p->l1_m * p->l1_m;
    const double phis[3] = {p->phi_u_rad, p->phi1_rad, p->phi2_rad};
    for (int i = 0; i < 3; i++) {
        pl->cphi[i] = cos(phis[i]);
        pl->sphi[i] = sin(phis[i]);
    }
    const double M[4] = {p->It_kg_m2, p->It_kg_m2, p->m1_kg + p->m2_kg, p->m2_kg};
    for (int i = 0; i < 4; i++) {
        pl->Minv[i] = 1.0 / M[i];
    }
    /* C = cm M + ck (K(25 degC magnets) + diag(0, 0, Kst, Kst)) */
    double K[4][4];
    stiffness(p, 1.0, K);
    for (int i = 0; i < 4; i++) {
        for (int j = 0; j < 4; j++) {
            pl->C[i][j] = p->ck_s * K[i][j] + ((i == j) ? p->cm_1_s * M[i] : 0.0);
        }
    }
    pl->C[2][2] += p->ck_s * p->ck_Kst_N_m;
    pl->C[3][3] += p->ck_s * p->ck_Kst_N_m;

    /* thermal states in equilibrium with the initial temperature */
    for (int c = 0; c < PLANT_N_CHAMBERS; c++) {
        pl->x[PLANT_X_AIR + c] = initial_temp_degc;
        pl->x[PLANT_X_TC + c] = initial_temp_degc;
    }
    for (int i = 0; i < PLANT_N_SPRINGS; i++) {
        pl->x[PLANT_X_TSPRING + i] = initial_temp_degc;
    }
    pl->x[PLANT_X_TMAG] = initial_temp_degc;

    /* rotor at rest at the static equilibrium of the linearised model (theta = 0) */
    const double s = magnet_scale(p, initial_temp_degc);
    stiffness(p, s, K);
    const double klat = plant_spring_lateral_stiffness(p, initial_temp_degc);
    K[2][2] += klat;
    K[3][3] += klat;
    const double k1 = p->k1_N_m, k2 = p->k2_N_m * s, fz2 = p->fz2_N * s;
    const double l1 = p->l1_m, l2 = p->l2_m;
    double b[4] = {
        -(k1 * l1 + p->fz1_N) * p->e1_m * pl->cphi[1] - (k2 * l2 + fz2) * p->e2_m * pl->cphi[2],
        -(k1 * l1 + p->fz1_N) * p->e1_m * pl->sphi[1] - (k2 * l2 + fz2) * p->e2_m * pl->sphi[2],
        k1 * p->e1_m * pl->cphi[1] + k2 * p->e2_m * pl->cphi[2],
        k2 * p->e2_m * pl->sphi[2],
    };
    double q0[4] = {0.0, 0.0, 0.0, 0.0};
    if (solve4(K, b, q0)) {
        for (int i = 0; i < 4; i++) {
            pl->x[PLANT_X_Q + i] = q0[i];
        }
    }

    pl->heater_line_len = (int)lround(p->heater_delay_s * 1000.0);
    plant_rng_seed(pl->rng, seed);
    plant_fault_init(pl, seed);
    plant_rng_seed(pl->rng_current, seed ^ 0x6d6f746f725f6941ull); /* "motor_iA" */
    pl->initialised = true;

    /* truth of the initial state */
    inputs_t in = {0};
    double dx[PLANT_NX];
    aux_t a;
    stage_ref_t ref;
    deriv(pl, &in, pl->x, dx, &a, &ref);
    fill_truth(pl, &a);
}

static bool check_finite(plant_t *pl, const double *x)
{
    double sum = 0.0; /* NaN or Inf anywhere makes the sum non-finite (Inf - Inf = NaN) */
    for (int i = 0; i < PLANT_NX; i++) {
        sum += x[i] * 0.0;
    }
    if (sum == 0.0) {
        return true;
    }
    for (int i = 0; i < PLANT_NX; i++) {
        if (!isfinite(x[i])) {
            char msg[PLANT_ERR_MSG_SIZE];
            snprintf(msg, sizeof msg, "non-finite %s at t = %.6f s", STATE_NAMES[i],
                     (double)pl->steps * pl->dt_s);
            set_error(pl, PLANT_ENONFINITE, msg);
            return false;
        }
    }
    return true;
}

static void fill_truth(plant_t *pl, const aux_t *a)
{
    plant_truth_t *t = &pl->truth;
    const double *x = pl->x;
    t->t_s = (double)pl->steps * pl->dt_s;
    t->theta_rad = x[PLANT_X_THETA];
    t->omega_rad_s = x[PLANT_X_OMEGA];
    t->omega_dot_rad_s2 = a->omega_dot;
    t->motor_omega_rad_s = x[PLANT_X_OMEGA] + x[PLANT_X_SLIP];
    for (int i = 0; i < 4; i++) {
        t->q[i] = x[PLANT_X_Q + i];
        t->qd[i] = x[PLANT_X_QD + i];
        t->qdd[i] = a->qdd[i];
    }
    t->motor_current_A = x[PLANT_X_CURRENT];
    t->motor_voltage_V = pl->speed_prescribed ? 0.0 : a->v_eff_V;
    for (int i = 0; i < PLANT_N_SPRINGS; i++) {
        t->spring_tension_N[i] = a->tension_N[i];
        t->spring_fx_N[i] = a->fx_N[i];
        t->spring_fy_N[i] = a->fy_N[i];
        t->spring_defl_m[i] = a->defl_m[i];
        t->spring_temp_degc[i] = x[PLANT_X_TSPRING + i];
        t->sma_z_N[i] = x[PLANT_X_Z + i];
        t->sma_z2_N[i] = a->z2_N[i];
    }
    for (int c = 0; c < PLANT_N_CHAMBERS; c++) {
        t->chamber_air_degc[c] = x[PLANT_X_AIR + c];
        t->heater_power_W[c] = pl->air_prescribed[c] ? 0.0 : pl->heater_now_W[c];
    }
    t->magnet_temp_degc = x[PLANT_X_TMAG];
    t->magnet_scale = a->mag_scale;
    t->ambient_degc = pl->ambient_degc;
    t->rel_a_m[0] = a->rel_a[0];
    t->rel_a_m[1] = a->rel_a[1];
    t->rel_b_m[0] = a->rel_b[0];
    t->rel_b_m[1] = a->rel_b[1];
    t->contact = a->contact;
    t->contact_force_N[0] = a->fn_N[0];
    t->contact_force_N[1] = a->fn_N[1];
    t->contact_max_force_N = pl->contact_max_in_period_N;
    t->contact_steps = pl->contact_steps;
    t->fault_active = pl->fault_active;
}

static double sense(double v, double noise, double range, bool *sat)
{
    v += noise;
    if (v > range) {
        *sat = true;
        return range;
    }
    if (v < -range) {
        *sat = true;
        return -range;
    }
    return v;
}

int plant_step_1ms(plant_t *pl, const plant_actuators_t *u, plant_sensors_t *y)
{
    if (!pl->initialised && pl->error == 0) {
        set_error(pl, PLANT_EINVAL, "plant not initialised");
    }
    if (pl->error != 0) {
        return pl->error;
    }
    const plant_params_t *p = &pl->p;
    double v_cmd = 0.0, duty[2] = {0.0, 0.0};
    if (u != NULL) {
        if (!isfinite(u->motor_voltage_V) || !isfinite(u->heater_duty_a) ||
            !isfinite(u->heater_duty_b)) {
            char msg[PLANT_ERR_MSG_SIZE];
            snprintf(msg, sizeof msg, "non-finite actuator command at t = %.6f s",
                     (double)pl->steps * pl->dt_s);
            set_error(pl, PLANT_ENONFINITE, msg);
            return pl->error;
        }
        v_cmd = u->motor_voltage_V;
        duty[0] = clamp(u->heater_duty_a, 0.0, 1.0);
        duty[1] = clamp(u->heater_duty_b, 0.0, 1.0);
    }
    plant_fault_begin_period(pl, (int64_t)(pl->steps / (uint64_t)pl->substeps));
    if (!(pl->fx.slip_torque_N_m < INFINITY) && pl->x[PLANT_X_SLIP] != 0.0) {
        /* the coupling grips again: both sides take the common speed (momentum kept) */
        pl->x[PLANT_X_OMEGA] += pl->x[PLANT_X_SLIP] * pl->p.motor_J_extra_kg_m2 * pl->inv_J;
        pl->x[PLANT_X_SLIP] = 0.0;
    }
    /* heater transport delay (1 ms resolution) */
    for (int c = 0; c < PLANT_N_CHAMBERS; c++) {
        /* a failed-open heater gives nothing, a welded one full power (fault.h); the power
         * enable is the heater's supply and cuts both: power already on its way to the air
         * (the transport delay) still arrives */
        const double d = pl->fx.heater[c] < 0 ? duty[c] : (double)pl->fx.heater[c];
        const double P = pl->heater_cut[c] ? 0.0 : d * p->heater_max_W;
        if (pl->heater_line_len == 0) {
            pl->heater_now_W[c] = P;
        } else {
            pl->heater_now_W[c] = pl->heater_line_W[c][pl->heater_line_pos];
            pl->heater_line_W[c][pl->heater_line_pos] = P;
        }
    }
    if (pl->heater_line_len > 0) {
        pl->heater_line_pos = (pl->heater_line_pos + 1) % pl->heater_line_len;
    }
    pl->motor_v_cmd_V = v_cmd;
    if (!check_finite(pl, pl->x)) { /* state set from outside (plant_set_mech_state etc.) */
        return pl->error;
    }
    const double vs = p->motor_supply_V;
    const inputs_t in = {clamp(v_cmd, -vs, vs), {pl->heater_now_W[0], pl->heater_now_W[1]}};

    const double dt = pl->dt_s;
    double k1[PLANT_NX], k2[PLANT_NX], k3[PLANT_NX], k4[PLANT_NX], xs[PLANT_NX];
    aux_t a;
    stage_ref_t ref;
    pl->contact_in_period = false;
    pl->contact_max_in_period_N = 0.0;
    for (int n = 0; n < pl->substeps; n++) {
        double *x = pl->x;
        if (n == 0) {
            deriv(pl, &in, x, k1, &a, &ref);
        } else {
            deriv_next(pl, &in, x, k1, &a, &ref);
        }
        if (a.contact) {
            pl->contact_in_period = true;
            pl->contact_steps++;
            pl->contact_max_in_period_N =
                fmax(pl->contact_max_in_period_N, fmax(a.fn_N[0], a.fn_N[1]));
        }
        for (int i = 0; i < PLANT_NX; i++) {
            xs[i] = x[i] + 0.5 * dt * k1[i];
        }
        deriv_stage(pl, &in, xs, k2, &ref);
        for (int i = 0; i < PLANT_NX; i++) {
            xs[i] = x[i] + 0.5 * dt * k2[i];
        }
        deriv_stage(pl, &in, xs, k3, &ref);
        for (int i = 0; i < PLANT_NX; i++) {
            xs[i] = x[i] + dt * k3[i];
        }
        deriv_stage(pl, &in, xs, k4, &ref);
        for (int i = 0; i < PLANT_NX; i++) {
            xs[i] = x[i] + dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        pl->steps++;
        if (!check_finite(pl, xs)) {
            return pl->error;
        }
        memcpy(pl->x, xs, sizeof xs);
    }
    /* state at the end of the period: truth and sensors */
    deriv(pl, &in, pl->x, k1, &a, &ref);
    if (a.contact) {
        pl->contact_in_period = true;
    }
    fill_truth(pl, &a);

    /* noise: always six draws per sample, in a fixed order (determinism) */
    double nz[6];
    for (int i = 0; i < 6; i++) {
        nz[i] = plant_rng_gauss(pl->rng, &pl->gauss_have, &pl->gauss_next);
    }
    /* the current sense: its own stream, drawn every sample too */
    const double nz_i =
        plant_rng_gauss(pl->rng_current, &pl->gauss_current_have, &pl->gauss_current_next);
    if (y != NULL) {
        const plant_truth_t *t = &pl->truth;
        memset(y, 0, sizeof(*y));
        const double cnt = floor(t->theta_rad / (2.0 * PLANT_PI) * p->encoder_counts_rev);
        y->encoder_count = (uint32_t)(uint64_t)(int64_t)fmod(cnt, 4294967296.0);
        const int64_t true_count = (int64_t)cnt;
        bool sat = false;
        y->probe_x_m =
            sense(p->probe_height_m * t->q[0], p->probe_noise_m * nz[0], p->probe_range_m, &sat);
        y->probe_y_m =
            sense(p->probe_height_m * t->q[1], p->probe_noise_m * nz[1], p->probe_range_m, &sat);
        y->probe_saturated = sat;
        sat = false;
        y->accel_x_m_s2 = sense(t->qdd[2], p->accel_noise_m_s2 * nz[2], p->accel_range_m_s2, &sat);
        y->accel_y_m_s2 = sense(t->qdd[3], p->accel_noise_m_s2 * nz[3], p->accel_range_m_s2, &sat);
        y->accel_saturated = sat;
        const double res = p->tc_resolution_degc;
        y->tc_a_degc = res * round((pl->x[PLANT_X_TC] + p->tc_noise_degc * nz[4]) / res);
        y->tc_b_degc = res * round((pl->x[PLANT_X_TC + 1] + p->tc_noise_degc * nz[5]) / res);
        y->contact = pl->contact_in_period;
        y->motor_current_A = pl->truth.motor_current_A + p->current_noise_A * nz_i;
        plant_fault_sensors(pl, y, true_count, nz); /* sets encoder_count from true_count */
    }
    return PLANT_OK;
}

const char *plant_last_error(const plant_t *pl)
{
    return pl->error_msg;
}

const plant_truth_t *plant_truth(const plant_t *pl)
{
    return &pl->truth;
}

/* Re-evaluate the truth after a setter changed the state (no time passes). */
static void refresh_truth(plant_t *pl)
{
    if (!pl->initialised || pl->error != 0) {
        return;
    }
    const double vs = pl->p.motor_supply_V;
    const inputs_t in = {clamp(pl->motor_v_cmd_V, -vs, vs),
                         {pl->heater_now_W[0], pl->heater_now_W[1]}};
    double dx[PLANT_NX];
    aux_t a;
    stage_ref_t ref;
    deriv(pl, &in, pl->x, dx, &a, &ref);
    fill_truth(pl, &a);
}

void plant_prescribe_speed(plant_t *pl, double omega_rad_s, double omega_dot_rad_s2)
{
    pl->speed_prescribed = true;
    pl->x[PLANT_X_OMEGA] = omega_rad_s;
    pl->omega_dot_cmd_rad_s2 = omega_dot_rad_s2;
    refresh_truth(pl);
}

void plant_release_speed(plant_t *pl)
{
    pl->speed_prescribed = false;
    pl->omega_dot_cmd_rad_s2 = 0.0;
    refresh_truth(pl);
}

void plant_set_heater_power(plant_t *pl, int chamber, bool on)
{
    if (chamber >= 0 && chamber < PLANT_N_CHAMBERS) {
        pl->heater_cut[chamber] = !on;
    }
}

void plant_prescribe_air(plant_t *pl, int chamber, double temp_degc)
{
    if (chamber < 0 || chamber >= PLANT_N_CHAMBERS) {
        return;
    }
    if (isnan(temp_degc)) {
        pl->air_prescribed[chamber] = false;
        refresh_truth(pl);
        return;
    }
    pl->air_prescribed[chamber] = true;
    pl->x[PLANT_X_AIR + chamber] = temp_degc;
    refresh_truth(pl);
}

void plant_set_ambient(plant_t *pl, double temp_degc)
{
    pl->ambient_degc = temp_degc;
    refresh_truth(pl);
}

void plant_set_mech_state(plant_t *pl, const double q[4], const double qd[4])
{
    for (int i = 0; i < 4; i++) {
        if (q != NULL) {
            pl->x[PLANT_X_Q + i] = q[i];
        }
        if (qd != NULL) {
            pl->x[PLANT_X_QD + i] = qd[i];
        }
    }
    refresh_truth(pl);
}

double plant_mech_energy_J(const plant_t *pl)
{
    const plant_params_t *p = &pl->p;
    const double *x = pl->x;
    const double M[4] = {p->It_kg_m2, p->It_kg_m2, p->m1_kg + p->m2_kg, p->m2_kg};
    const double s = magnet_scale(p, x[PLANT_X_TMAG]);
    double K[4][4];
    stiffness(p, s, K);
    double E = 0.0;
    for (int i = 0; i < 4; i++) {
        E += 0.5 * M[i] * x[PLANT_X_QD + i] * x[PLANT_X_QD + i];
        for (int j = 0; j < 4; j++) {
            E += 0.5 * x[PLANT_X_Q + i] * K[i][j] * x[PLANT_X_Q + j];
        }
    }
    const double ct = cos(x[PLANT_X_THETA]), st = sin(x[PLANT_X_THETA]);
    const double c1 = ct * pl->cphi[1] - st * pl->sphi[1];
    const double s1 = st * pl->cphi[1] + ct * pl->sphi[1];
    const double c2 = ct * pl->cphi[2] - st * pl->sphi[2];
    const double s2 = st * pl->cphi[2] + ct * pl->sphi[2];
    const double xa = p->l1_m * x[0] + p->e1_m * c1 - x[2], ya = p->l1_m * x[1] + p->e1_m * s1;
    const double xb = p->l2_m * x[0] + p->e2_m * c2 - x[2];
    const double yb = p->l2_m * x[1] + p->e2_m * s2 - x[3];
    const double ra = xa * xa + ya * ya, rb = xb * xb + yb * yb;
    E += 0.25 * p->kappa1_N_m3 * ra * ra + 0.25 * p->kappa2_N_m3 * s * rb * rb;
    if (p->spring_model == PLANT_SPRING_LINEAR) {
        E += 0.5 * p->linear_K_N_m * (x[2] * x[2] + x[3] * x[3]);
    }
    return E;
}

void plant_jacobian(const plant_t *pl, double J[PLANT_NX][PLANT_NX])
{
    /* perturbation per state, scaled to its typical size */
    static const double H[PLANT_NX] = {
        1e-7, 1e-7, 1e-8, 1e-8, 1e-6, 1e-6, 1e-7, 1e-7, 1e-6, 1e-5, 1e-6, 1e-4, 1e-4, 1e-4, 1e-4,
        1e-4, 1e-4, 1e-4, 1e-7, 1e-7, 1e-7, 1e-7, 1e-4, 1e-4, 1e-7, 1e-7, 1e-7, 1e-7, 1e-5,
    };
    const inputs_t in = {0.0, {0.0, 0.0}};
    double xp[PLANT_NX], xm[PLANT_NX], fp[PLANT_NX], fm[PLANT_NX];
    aux_t a;
    stage_ref_t ref;
    for (int j = 0; j < PLANT_NX; j++) {
        memcpy(xp, pl->x, sizeof xp);
        memcpy(xm, pl->x, sizeof xm);
        xp[j] += H[j];
        xm[j] -= H[j];
        deriv(pl, &in, xp, fp, &a, &ref);
        deriv(pl, &in, xm, fm, &a, &ref);
        for (int i = 0; i < PLANT_NX; i++) {
            J[i][j] = (fp[i] - fm[i]) / (2.0 * H[j]);
        }
    }
}
