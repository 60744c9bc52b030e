/* Inline implementation of the spring module (hil_plant/spring.h), shared by spring.c (the
 * public functions) and plant.c (the hot loop, where inlining matters). Internal header. */
#ifndef HIL_PLANT_SPRING_IMPL_H
#define HIL_PLANT_SPRING_IMPL_H

#include "hil_plant/spring.h"

#include <math.h>

/* cs from 1/cs = 0.55 (h/r) coth(0.4 h/r) - 1 (eq. 16), given hr = h/r and e = exp(0.8 hr):
 * coth(0.4 hr) = (e + 1) / (e - 1), so cs = (e - 1) / (0.55 hr (e + 1) - (e - 1)) */
static inline double sp_cs_from_exp(double hr, double e)
{
    const double em1 = e - 1.0;
    return em1 / (0.55 * hr * (e + 1.0) - em1);
}

static inline double sp_cs(double h_m, double inv_r)
{
    const double hr = h_m * inv_r;
    return sp_cs_from_exp(hr, exp(0.80 * hr));
}

static inline void sp_geometry(int face, double hp_m, double x_m, double y_m, double xd_m_s,
                               double yd_m_s, plant_spring_geom_t *g)
{
    /* stretching direction a and lateral direction l per face (constant-folded when face is
     * a literal) */
    static const double A[PLANT_N_SPRINGS][4] = {
        [PLANT_SPRING_NEG_X] = {1.0, 0.0, 0.0, 1.0},
        [PLANT_SPRING_POS_X] = {-1.0, 0.0, 0.0, 1.0},
        [PLANT_SPRING_NEG_Y] = {0.0, 1.0, 1.0, 0.0},
        [PLANT_SPRING_POS_Y] = {0.0, -1.0, 1.0, 0.0},
    };
    const double *d = A[face];
    const double s = hp_m + d[0] * x_m + d[1] * y_m;
    const double w = d[2] * x_m + d[3] * y_m;
    const double sd = d[0] * xd_m_s + d[1] * yd_m_s;
    const double wd = d[2] * xd_m_s + d[3] * yd_m_s;
    const double h = sqrt(s * s + w * w);
    const double ih = 1.0 / h;
    g->h_m = h;
    g->hd_m_s = (s * sd + w * wd) * ih;
    g->phi0_rad = atan(w / s);
    g->ax = d[0];
    g->ay = d[1];
    g->lx = d[2];
    g->ly = d[3];
    /* cos and sin of phi0 without trigonometry, used by sp_force */
    g->cphi = s * ih;
    g->sphi = w * ih;
}

/* Eq. 17 in the spring's local frame: axial (fa) and lateral (fl) force on the housing from
 * the tension N, the clamping angle phi0, its cosine and sine and cs(h). */
static inline void sp_force_local(double N_N, double phi0_rad, double cphi, double sphi, double cs,
                                  double *fa, double *fl)
{
    const double S = phi0_rad * N_N * cs;
    *fa = -(N_N * cphi - S * sphi);
    *fl = -(N_N * sphi + S * cphi);
}

static inline void sp_force(const plant_spring_geom_t *g, double inv_r, double N_N, double *fx_N,
                            double *fy_N)
{
    double fa, fl;
    sp_force_local(N_N, g->phi0_rad, g->cphi, g->sphi, sp_cs(g->h_m, inv_r), &fa, &fl);
    *fx_N = fa * g->ax + fl * g->lx;
    *fy_N = fa * g->ay + fl * g->ly;
}

static inline double sp_steel_tension(const plant_params_t *p, double u_m)
{
    if (u_m >= 0.0) {
        return p->steel_Ft0_N + p->steel_Kt_N_m * u_m;
    }
    return p->steel_Ft0_N + p->spring_Ksolid_N_m * u_m;
}

typedef plant_sma_const_t sp_sma_k_t;

/* fast paths of r^n: 1 n = 0.5 (sqrt), 2 n = 1, 3 n = 2, 0 pow */
static inline int sp_bw_mode(double n)
{
    return (n == 0.5) ? 1 : ((n == 1.0) ? 2 : ((n == 2.0) ? 3 : 0));
}

static inline double sp_bw_pow(int mode, double n, double r)
{
    if (mode == 1) {
        return sqrt(r);
    }
    if (mode == 2) {
        return r;
    }
    if (mode == 3) {
        return r * r;
    }
    return pow(r, n);
}

static inline void sp_sma_k(const plant_params_t *p, sp_sma_k_t *k)
{
    const double u0 = p->sma_u0_m, lam = p->sma_lambda_m;
    const double E = exp(-u0 / lam);
    k->inv_lam = 1.0 / lam;
    k->E_lam = E / lam;
    k->inv_den = 1.0 / ((1.0 - E) - u0 * E / lam);
    k->inv_dT[0] = 1.0 / (p->sma_T_mid_degc - p->sma_T_lo_degc);
    k->inv_dT[1] = 1.0 / (p->sma_T_hi_degc - p->sma_T_mid_degc);
    k->T_node[0] = p->sma_T_lo_degc;
    k->T_node[1] = p->sma_T_mid_degc;
    k->T_node[2] = p->sma_T_hi_degc;
    const double lo[6] = {p->sma_F0_lo_N, p->sma_kb_lo_N_m, p->sma_kh_lo_N_m,
                          p->sma_zs_lo_N, p->sma_zs2_lo_N,  p->sma_ksoft_lo_N_m};
    const double mid[6] = {p->sma_F0_mid_N, p->sma_kb_mid_N_m, p->sma_kh_mid_N_m,
                           p->sma_zs_mid_N, p->sma_zs2_mid_N,  p->sma_ksoft_mid_N_m};
    const double hi[6] = {p->sma_F0_hi_N, p->sma_kb_hi_N_m, p->sma_kh_hi_N_m,
                          p->sma_zs_hi_N, p->sma_zs2_hi_N,  p->sma_ksoft_hi_N_m};
    for (int j = 0; j < 6; j++) {
        k->node[0][j] = lo[j];
        k->slope[0][j] = mid[j] - lo[j];
        k->node[1][j] = mid[j];
        k->slope[1][j] = hi[j] - mid[j];
    }
    k->u0 = u0;
    k->bw_mode = sp_bw_mode(p->sma_bw_n);
    k->bw_n = p->sma_bw_n;
    k->bw2_mode = sp_bw_mode(p->sma_bw2_n);
    k->bw2_n = p->sma_bw2_n;
    k->inv_uy2 = 1.0 / p->sma_uy2_m;
    k->inv_usoft = 1.0 / p->sma_usoft_m;
    k->soft =
        p->sma_ksoft_lo_N_m != 0.0 || p->sma_ksoft_mid_N_m != 0.0 || p->sma_ksoft_hi_N_m != 0.0;
    for (int j = 0; j < 3; j++) {
        const double sg = (double)(j - 1); /* sgn(z u') */
        k->bw_fac[j] = p->sma_bw_beta * sg + 1.0 - p->sma_bw_beta;
    }
}

/* Piecewise-linear interpolation through three nodes, held constant outside: one segment
 * and weight for all four coefficients (node + (next node - node) w). */
static inline void sp_sma_coef(const sp_sma_k_t *k, double T, plant_sma_coef_t *c)
{
    int seg; /* node pair: 0 = lo-mid, 1 = mid-hi */
    double w;
    if (T <= k->T_node[0]) {
        seg = 0;
        w = 0.0;
    } else if (T <= k->T_node[1]) {
        seg = 0;
        w = (T - k->T_node[0]) * k->inv_dT[0];
    } else if (T < k->T_node[2]) {
        seg = 1;
        w = (T - k->T_node[1]) * k->inv_dT[1];
    } else {
        seg = 1;
        w = 1.0;
    }
    const double *n = k->node[seg], *d = k->slope[seg];
    c->F0_N = n[0] + d[0] * w;
    c->kb_N_m = n[1] + d[1] * w;
    c->kh_N_m = n[2] + d[2] * w;
    c->zs_N = n[3] + d[3] * w;
    c->zs2_N = n[4] + d[4] * w;
    c->ksoft_N_m = n[5] + d[5] * w;
    c->D_N = (c->F0_N - c->kb_N_m * k->u0) * k->inv_den;
    c->kinf_N_m = c->kb_N_m - c->D_N * k->E_lam;
}

/* Argument of the backbone's exponential, exp(-u / lambda) */
static inline double sp_sma_backbone_arg(const sp_sma_k_t *k, double u_m)
{
    return -u_m * k->inv_lam;
}

/* Lossless softening about u0: ksoft d / sqrt(1 + (d / usoft)^2), d = u - u0. Stiffness
 * ksoft at u0, nearly constant while |d| << usoft and falling as (1 + (d / usoft)^2)^(-3/2)
 * beyond, the force bounded by ksoft usoft: a spring that is stiffer in small motions than in
 * large ones without dissipating (a conservative force of u alone), which the Bouc-Wen
 * elements cannot give (they soften only by yielding). */
static inline double sp_sma_soft(const sp_sma_k_t *k, const plant_sma_coef_t *c, double u_m)
{
    const double d = u_m - k->u0, r = d * k->inv_usoft;
    return c->ksoft_N_m * d / sqrt(1.0 + r * r);
}

/* Backbone Nb(u) given E = exp(sp_sma_backbone_arg(u)) (unused for u < 0) */
static inline double sp_sma_backbone_e(const sp_sma_k_t *k, const plant_sma_coef_t *c, double u_m,
                                       double E)
{
    const double Nb = (u_m < 0.0) ? (c->kinf_N_m + c->D_N * k->inv_lam) * u_m
                                  : c->kinf_N_m * u_m + c->D_N * (1.0 - E);
    return k->soft ? Nb + sp_sma_soft(k, c, u_m) : Nb;
}

static inline double sp_sma_backbone(const sp_sma_k_t *k, const plant_sma_coef_t *c, double u_m)
{
    const double E = (u_m < 0.0) ? 0.0 : exp(sp_sma_backbone_arg(k, u_m));
    return sp_sma_backbone_e(k, c, u_m, E);
}

static inline double sp_sma_zdot(const sp_sma_k_t *k, const plant_sma_coef_t *c, double z_N,
                                 double ud_m_s)
{
    const double rn = sp_bw_pow(k->bw_mode, k->bw_n, fabs(z_N) / c->zs_N);
    const double zu = z_N * ud_m_s;
    const int sg = (zu > 0.0) - (zu < 0.0);
    return c->kh_N_m * ud_m_s * (1.0 - rn * k->bw_fac[sg + 1]);
}

/* the wide element: dy/dt = (ud / uy2) [1 - |y|^n2 (beta sgn(y ud) + 1 - beta)] */
static inline double sp_sma_y2dot(const sp_sma_k_t *k, double y, double ud_m_s)
{
    const double rn = sp_bw_pow(k->bw2_mode, k->bw2_n, fabs(y));
    const double yu = y * ud_m_s;
    const int sg = (yu > 0.0) - (yu < 0.0);
    return k->inv_uy2 * ud_m_s * (1.0 - rn * k->bw_fac[sg + 1]);
}

#endif /* HIL_PLANT_SPRING_IMPL_H */
