/* Spring geometry (eqs. 16-17), steel law and the reduced hysteretic SMA law: the public
 * functions; the bodies are in spring_impl.h. */
#include "hil_plant/spring.h"
#include "spring_impl.h"

#include <math.h>

double plant_spring_cs(double h_m, double r_m)
{
    return sp_cs(h_m, 1.0 / r_m);
}

void plant_spring_geometry(int face, double hp_m, double x_m, double y_m, double xd_m_s,
                           double yd_m_s, plant_spring_geom_t *g)
{
    sp_geometry(face, hp_m, x_m, y_m, xd_m_s, yd_m_s, g);
}

void plant_spring_force(const plant_spring_geom_t *g, double r_m, double N_N, double *fx_N,
                        double *fy_N)
{
    sp_force(g, 1.0 / r_m, N_N, fx_N, fy_N);
}

double plant_steel_tension(const plant_params_t *p, double u_m)
{
    return sp_steel_tension(p, u_m);
}

void plant_sma_coef(const plant_params_t *p, double T_degc, plant_sma_coef_t *c)
{
    sp_sma_k_t k;
    sp_sma_k(p, &k);
    sp_sma_coef(&k, T_degc, c);
}

double plant_sma_backbone(const plant_params_t *p, const plant_sma_coef_t *c, double u_m)
{
    sp_sma_k_t k;
    sp_sma_k(p, &k);
    return sp_sma_backbone(&k, c, u_m);
}

double plant_sma_zdot(const plant_params_t *p, const plant_sma_coef_t *c, double z_N, double ud_m_s)
{
    sp_sma_k_t k;
    sp_sma_k(p, &k);
    return sp_sma_zdot(&k, c, z_N, ud_m_s);
}

double plant_sma_y2dot(const plant_params_t *p, double y, double ud_m_s)
{
    sp_sma_k_t k;
    sp_sma_k(p, &k);
    return sp_sma_y2dot(&k, y, ud_m_s);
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
        K = c.kinf_N_m + c.D_N / p->sma_lambda_m * exp(-u / p->sma_lambda_m) + c.kh_N_m +
            c.zs2_N / p->sma_uy2_m + c.ksoft_N_m;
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
    sp_sma_k_t kc;
    sp_sma_k(p, &kc);
    plant_sma_coef_t c;
    sp_sma_coef(&kc, T_degc, &c);
    double z = 0.0, y = 0.0;
    double sum = 0.0, sum_s = 0.0, sum_c = 0.0, energy = 0.0;
    size_t n_loop = 0;
    for (int k = 0; k < cycles; k++) {
        const bool last = (k == cycles - 1);
        for (size_t i = 0; i < nc; i++) {
            const double t = dt * (double)i; /* phase restarts every cycle: exact periodicity */
            if (last) {
                const double s = sin(w * t), co = cos(w * t);
                const double N = sp_sma_backbone(&kc, &c, u0 + A_m * s) + z + c.zs2_N * y;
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
            const double k1 = sp_sma_zdot(&kc, &c, z, ud0);
            const double k2 = sp_sma_zdot(&kc, &c, z + 0.5 * dt * k1, ud1);
            const double k3 = sp_sma_zdot(&kc, &c, z + 0.5 * dt * k2, ud1);
            const double k4 = sp_sma_zdot(&kc, &c, z + dt * k3, ud2);
            const double m1 = sp_sma_y2dot(&kc, y, ud0);
            const double m2 = sp_sma_y2dot(&kc, y + 0.5 * dt * m1, ud1);
            const double m3 = sp_sma_y2dot(&kc, y + 0.5 * dt * m2, ud1);
            const double m4 = sp_sma_y2dot(&kc, y + dt * m3, ud2);
            z += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
            y += dt / 6.0 * (m1 + 2.0 * m2 + 2.0 * m3 + m4);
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
