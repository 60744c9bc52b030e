/* Spring geometry (eqs. 16-17), steel law and the reduced hysteretic SMA law. */
#include "hil_plant/spring.h"

#include <math.h>

double plant_spring_cs(double h_m, double r_m)
{
    const double hr = h_m / r_m;
    const double e = exp(0.80 * hr);
    const double inv = 0.55 * hr * (e + 1.0) / (e - 1.0) - 1.0;
    return 1.0 / inv;
}

void plant_spring_geometry(int face, double hp_m, double x_m, double y_m, double xd_m_s,
                           double yd_m_s, plant_spring_geom_t *g)
{
    /* stretching direction a and lateral direction l per face */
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
    g->h_m = h;
    g->hd_m_s = (s * sd + w * wd) / h;
    g->phi0_rad = atan(w / s);
    g->ax = d[0];
    g->ay = d[1];
    g->lx = d[2];
    g->ly = d[3];
    /* cos and sin of phi0 without trigonometry, used by plant_spring_force */
    g->cphi = s / h;
    g->sphi = w / h;
}

void plant_spring_force(const plant_spring_geom_t *g, double r_m, double N_N, double *fx_N,
                        double *fy_N)
{
    const double S = g->phi0_rad * N_N * plant_spring_cs(g->h_m, r_m);
    const double fa = -(N_N * g->cphi - S * g->sphi);
    const double fl = -(N_N * g->sphi + S * g->cphi);
    *fx_N = fa * g->ax + fl * g->lx;
    *fy_N = fa * g->ay + fl * g->ly;
}

double plant_steel_tension(const plant_params_t *p, double u_m)
{
    if (u_m >= 0.0) {
        return p->steel_Ft0_N + p->steel_Kt_N_m * u_m;
    }
    return p->steel_Ft0_N + p->spring_Ksolid_N_m * u_m;
}

/* Piecewise-linear interpolation through three nodes, held constant outside. */
static double interp3(double T, double T0, double T1, double T2, double v0, double v1, double v2)
{
    if (T <= T0) {
        return v0;
    }
    if (T >= T2) {
        return v2;
    }
    if (T <= T1) {
        return v0 + (v1 - v0) * (T - T0) / (T1 - T0);
    }
    return v1 + (v2 - v1) * (T - T1) / (T2 - T1);
}

void plant_sma_coef(const plant_params_t *p, double T_degc, plant_sma_coef_t *c)
{
    const double T0 = p->sma_T_lo_degc, T1 = p->sma_T_mid_degc, T2 = p->sma_T_hi_degc;
    c->F0_N = interp3(T_degc, T0, T1, T2, p->sma_F0_lo_N, p->sma_F0_mid_N, p->sma_F0_hi_N);
    c->kb_N_m = interp3(T_degc, T0, T1, T2, p->sma_kb_lo_N_m, p->sma_kb_mid_N_m, p->sma_kb_hi_N_m);
    c->kh_N_m = interp3(T_degc, T0, T1, T2, p->sma_kh_lo_N_m, p->sma_kh_mid_N_m, p->sma_kh_hi_N_m);
    c->zs_N = interp3(T_degc, T0, T1, T2, p->sma_zs_lo_N, p->sma_zs_mid_N, p->sma_zs_hi_N);
    const double u0 = p->sma_u0_m, lam = p->sma_lambda_m;
    const double E = exp(-u0 / lam);
    c->D_N = (c->F0_N - c->kb_N_m * u0) / ((1.0 - E) - u0 * E / lam);
    c->kinf_N_m = c->kb_N_m - c->D_N * E / lam;
}

double plant_sma_backbone(const plant_params_t *p, const plant_sma_coef_t *c, double u_m)
{
    const double lam = p->sma_lambda_m;
    if (u_m < 0.0) {
        return (c->kinf_N_m + c->D_N / lam) * u_m;
    }
    return c->kinf_N_m * u_m + c->D_N * (1.0 - exp(-u_m / lam));
}

double plant_sma_zdot(const plant_params_t *p, const plant_sma_coef_t *c, double z_N, double ud_m_s)
{
    const double r = fabs(z_N) / c->zs_N;
    double rn;
    if (p->sma_bw_n == 0.5) {
        rn = sqrt(r);
    } else if (p->sma_bw_n == 1.0) {
        rn = r;
    } else {
        rn = pow(r, p->sma_bw_n);
    }
    const double zu = z_N * ud_m_s;
    const double sg = (zu > 0.0) ? 1.0 : ((zu < 0.0) ? -1.0 : 0.0);
    return c->kh_N_m * ud_m_s * (1.0 - rn * (p->sma_bw_beta * sg + 1.0 - p->sma_bw_beta));
}

double plant_spring_lateral_stiffness(const plant_params_t *p, double T_degc)
{
    const double hp = p->spring_hp_m;
    const double u = hp - p->spring_h0_m;
    double K, F0;
    if (p->spring_model == PLANT_SPRING_LINEAR) {
        return p->linear_K_N_m;
    }
    if (p->spring_model == PLANT_SPRING_SMA) {
        plant_sma_coef_t c;
        plant_sma_coef(p, T_degc, &c);
        F0 = plant_sma_backbone(p, &c, u);
        K = c.kinf_N_m + c.D_N / p->sma_lambda_m * exp(-u / p->sma_lambda_m) + c.kh_N_m;
    } else {
        F0 = plant_steel_tension(p, u);
        K = p->steel_Kt_N_m;
    }
    return 2.0 * (K + F0 / hp * (1.0 + plant_spring_cs(hp, p->spring_r_m)));
}

int plant_sma_complex_modulus(const plant_params_t *p, double T_degc, double A_m, double f_hz,
                              int cycles, plant_sma_modulus_t *out, double *loop_u, double *loop_N,
                              size_t loop_cap, size_t *loop_n)
{
    if (!(A_m > 0.0) || !(f_hz > 0.0) || cycles < 2 || out == NULL || !(p->physics_dt_s > 0.0)) {
        return PLANT_EINVAL;
    }
    const long nc_l = lround(1.0 / (f_hz * p->physics_dt_s));
    if (nc_l < 16 || nc_l > 100000000L) {
        return PLANT_EINVAL;
    }
    const size_t nc = (size_t)nc_l;
    const double dt = 1.0 / (f_hz * (double)nc); /* integer number of steps per cycle */
    const double w = 2.0 * PLANT_PI * f_hz;
    const double u0 = p->sma_u0_m;
    plant_sma_coef_t c;
    plant_sma_coef(p, T_degc, &c);
    double z = 0.0;
    double sum = 0.0, sum_s = 0.0, sum_c = 0.0, energy = 0.0;
    size_t n_loop = 0;
    for (int k = 0; k < cycles; k++) {
        const bool last = (k == cycles - 1);
        for (size_t i = 0; i < nc; i++) {
            const double t = dt * (double)i; /* phase restarts every cycle: exact periodicity */
            if (last) {
                const double s = sin(w * t), co = cos(w * t);
                const double N = plant_sma_backbone(p, &c, u0 + A_m * s) + z;
                sum += N;
                sum_s += N * s;
                sum_c += N * co;
                energy += N * A_m * w * co * dt;
                if (loop_u != NULL && loop_N != NULL && n_loop < loop_cap) {
                    loop_u[n_loop] = u0 + A_m * s;
                    loop_N[n_loop] = N;
                    n_loop++;
                }
            }
            const double ud0 = A_m * w * cos(w * t);
            const double ud1 = A_m * w * cos(w * (t + 0.5 * dt));
            const double ud2 = A_m * w * cos(w * (t + dt));
            const double k1 = plant_sma_zdot(p, &c, z, ud0);
            const double k2 = plant_sma_zdot(p, &c, z + 0.5 * dt * k1, ud1);
            const double k3 = plant_sma_zdot(p, &c, z + 0.5 * dt * k2, ud1);
            const double k4 = plant_sma_zdot(p, &c, z + dt * k3, ud2);
            z += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
    }
    const double n = (double)nc;
    out->Fs0_N = sum / n;
    out->ks_N_m = 2.0 * sum_s / n / A_m;
    out->kl_N_m = 2.0 * sum_c / n / A_m;
    out->eta = out->kl_N_m / out->ks_N_m;
    out->energy_J = energy;
    if (loop_n != NULL) {
        *loop_n = n_loop;
    }
    return PLANT_OK;
}
