/* hil_plant_sma_modulus: complex modulus (Fs0, ks, eta) of the reduced SMA spring law under
 * harmonic deflection u0 + A sin(2 pi f t), on a (T, A, f) grid, as the paper's Fig. 3. */
#include "hil_plant/plant.h"
#include "hil_plant/spring.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char USAGE[] =
    "usage: hil_plant_sma_modulus [--temps-c LIST] [--amps-mm LIST] [--freqs-hz LIST]\n"
    "                             [--cycles N] [--params FILE] [--set FIELD=VALUE]\n"
    "                             [--out PATH] [--loops-out PATH]\n"
    "\n"
    "Drives the SMA spring law of the 'sma' configuration (plus --params / --set) at constant\n"
    "spring temperature with u(t) = sma_u0_m + A sin(2 pi f t) for N cycles (default 6),\n"
    "integrating its hysteretic state with RK4 at physics_dt_s, and evaluates the last cycle:\n"
    "  Fs0 mean force [N], ks storage stiffness [N/mm], kl loss stiffness [N/mm],\n"
    "  eta = kl / ks, energy dissipated per cycle [mJ].\n"
    "LISTs are comma-separated. Defaults: temps 30,50,70; amps 0.25,0.5,0.75,1,1.5,2,3;\n"
    "freqs 5,10,15.\n"
    "--out writes the table as CSV (default '-' = stdout); --loops-out writes the\n"
    "force-deflection loop of each (T, A) at the first frequency as CSV\n"
    "(temp_c, amp_mm, u_mm, force_N) for plotting (hil_plant/tools/plot_sma_modulus.py).\n";

#define MAXN 32

static int parse_list(const char *s, double *v, int *n)
{
    char buf[512];
    if (strlen(s) >= sizeof buf) {
        return -1;
    }
    strcpy(buf, s);
    *n = 0;
    char *save = NULL;
    for (char *t = strtok_r(buf, ",", &save); t != NULL; t = strtok_r(NULL, ",", &save)) {
        char *end;
        errno = 0;
        const double d = strtod(t, &end);
        if (end == t || *end != '\0' || errno != 0 || !isfinite(d) || *n >= MAXN) {
            return -1;
        }
        v[(*n)++] = d;
    }
    return *n > 0 ? 0 : -1;
}

static int bad(const char *what, const char *v)
{
    fprintf(stderr, "hil_plant_sma_modulus: %s: bad value '%s' (see --help)\n", what, v);
    return 2;
}

int main(int argc, char **argv)
{
    double temps[MAXN] = {30, 50, 70}, amps[MAXN] = {0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0};
    double freqs[MAXN] = {5, 10, 15};
    int nt = 3, na = 7, nf = 3, cycles = 6;
    const char *out = "-", *loops = NULL;
    static plant_params_t p;
    (void)plant_params_builtin(&p, "sma");
    char err[256];
    for (int i = 1; i < argc; i++) {
        const char *o = argv[i];
        if (strcmp(o, "--help") == 0 || strcmp(o, "-h") == 0) {
            fputs(USAGE, stdout);
            return 0;
        }
        if (i + 1 >= argc) {
            return bad(o, "(missing)");
        }
        const char *v = argv[++i];
        if (strcmp(o, "--temps-c") == 0) {
            if (parse_list(v, temps, &nt) != 0) {
                return bad(o, v);
            }
        } else if (strcmp(o, "--amps-mm") == 0) {
            if (parse_list(v, amps, &na) != 0) {
                return bad(o, v);
            }
        } else if (strcmp(o, "--freqs-hz") == 0) {
            if (parse_list(v, freqs, &nf) != 0) {
                return bad(o, v);
            }
        } else if (strcmp(o, "--cycles") == 0) {
            char *end;
            long c = strtol(v, &end, 10);
            if (end == v || *end != '\0' || c < 2 || c > 1000) {
                return bad(o, v);
            }
            cycles = (int)c;
        } else if (strcmp(o, "--params") == 0) {
            if (plant_params_load_file(&p, v, err, sizeof err) != PLANT_OK) {
                fprintf(stderr, "hil_plant_sma_modulus: %s\n", err);
                return 2;
            }
        } else if (strcmp(o, "--set") == 0) {
            char field[96];
            const char *eq = strchr(v, '=');
            char *end;
            if (eq == NULL || (size_t)(eq - v) >= sizeof field) {
                return bad(o, v);
            }
            memcpy(field, v, (size_t)(eq - v));
            field[eq - v] = '\0';
            const double d = strtod(eq + 1, &end);
            if (end == eq + 1 || *end != '\0' || plant_params_set(&p, field, d) != PLANT_OK) {
                return bad(o, v);
            }
        } else if (strcmp(o, "--out") == 0) {
            out = v;
        } else if (strcmp(o, "--loops-out") == 0) {
            loops = v;
        } else {
            fprintf(stderr, "hil_plant_sma_modulus: unknown option '%s' (see --help)\n", o);
            return 2;
        }
    }
    if (plant_params_validate(&p, err, sizeof err) != PLANT_OK) {
        fprintf(stderr, "hil_plant_sma_modulus: parameters: %s\n", err);
        return 2;
    }
    FILE *f = strcmp(out, "-") == 0 ? stdout : fopen(out, "w");
    if (f == NULL) {
        fprintf(stderr, "hil_plant_sma_modulus: --out %s: %s\n", out, strerror(errno));
        return 2;
    }
    FILE *lf = NULL;
    if (loops != NULL) {
        lf = fopen(loops, "w");
        if (lf == NULL) {
            fprintf(stderr, "hil_plant_sma_modulus: --loops-out %s: %s\n", loops, strerror(errno));
            return 2;
        }
        fprintf(lf, "temp_c,amp_mm,u_mm,force_N\n");
    }
    static double lu[200000], lN[200000];
    fprintf(f, "temp_c,amp_mm,freq_hz,Fs0_N,ks_N_mm,kl_N_mm,eta,energy_mJ\n");
    for (int it = 0; it < nt; it++) {
        for (int ia = 0; ia < na; ia++) {
            for (int jf = 0; jf < nf; jf++) {
                plant_sma_modulus_t m;
                size_t nl = 0;
                const bool want = (lf != NULL && jf == 0);
                if (plant_sma_complex_modulus(&p, temps[it], amps[ia] * 1e-3, freqs[jf], cycles, &m,
                                              want ? lu : NULL, want ? lN : NULL,
                                              sizeof lu / sizeof lu[0], &nl) != PLANT_OK) {
                    fprintf(stderr, "hil_plant_sma_modulus: bad grid point T=%g A=%g f=%g\n",
                            temps[it], amps[ia], freqs[jf]);
                    return 2;
                }
                fprintf(f, "%.2f,%.4f,%.3f,%.5f,%.6f,%.6f,%.6f,%.6f\n", temps[it], amps[ia],
                        freqs[jf], m.Fs0_N, m.ks_N_m * 1e-3, m.kl_N_m * 1e-3, m.eta,
                        m.energy_J * 1e3);
                for (size_t k = 0; want && k < nl; k += 10) {
                    fprintf(lf, "%.2f,%.4f,%.6f,%.6f\n", temps[it], amps[ia], lu[k] * 1e3, lN[k]);
                }
            }
        }
    }
    if (lf != NULL) {
        fclose(lf);
    }
    if (f != stdout) {
        fclose(f);
    }
    return 0;
}
