/* hil_plant_sma_modulus: complex modulus (Fs0, ks, eta) of the reduced SMA spring law under
 * harmonic deflection u0 + A sin(2 pi f t), on a (T, A, f) grid, as the paper's Fig. 3. */
#include "hil_plant/plant.h"
#include "hil_plant/spring.h"

#include "cli_args.h"

#include <errno.h>
#include <float.h>
#include <getopt.h> /* struct option */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char USAGE[] =
    "usage: hil_plant_sma_modulus [--temps-degc LIST] [--amps-mm LIST] [--freqs-hz LIST]\n"
    "                             [--cycles N] [--params FILE] [--set FIELD=VALUE]\n"
    "                             [--out PATH] [--loops-out PATH]\n"
    "\n"
    "Drives the SMA spring law of the 'sma' configuration (plus --params / --set) at constant\n"
    "spring temperature with u(t) = sma_u0_m + A sin(2 pi f t) for N cycles (default 6),\n"
    "integrating its hysteretic state with RK4 at physics_dt_s, and evaluates the last cycle:\n"
    "  Fs0 mean force [N], ks storage stiffness [N/mm], kl loss stiffness [N/mm],\n"
    "  eta = kl / ks, energy dissipated per cycle [mJ].\n"
    "LISTs are comma-separated, at most 32 items. Defaults: temps 30,50,70 (each -20..120);\n"
    "amps 0.25,0.5,0.75,1,1.5,2,3 (each 0.001..10); freqs 5,10,15 (each 0.1..200);\n"
    "cycles 2..1000.\n"
    "--out writes the table as CSV (default '-' = stdout); --loops-out writes the\n"
    "force-deflection loop of each (T, A) at the first frequency as CSV\n"
    "(temp_c, amp_mm, u_mm, force_N) for plotting (hil_plant/tools/plot_sma_modulus.py).\n"
    "Exit status (README.md): 0 ok, 2 bad arguments or parameters, 3 a non-finite result or a\n"
    "write that failed.\n";

#define MAXN 32

/* Argument ranges (closed; --help lists them). */
#define TEMP_MIN_DEGC -20.0 /* [degC] spring temperature */
#define TEMP_MAX_DEGC 120.0 /* [degC] */
#define AMP_MIN_MM    1e-3  /* [mm] deflection amplitude */
#define AMP_MAX_MM    10.0  /* [mm] */
#define FREQ_MIN_HZ   0.1   /* [Hz] */
#define FREQ_MAX_HZ   200.0 /* [Hz] */

static const char PROG[] = "hil_plant_sma_modulus";

enum { OPT_TEMPS = 256, OPT_AMPS, OPT_FREQS, OPT_CYCLES, OPT_PARAMS, OPT_SET, OPT_OUT, OPT_LOOPS };

static const struct option LONG_OPTS[] = {
    {"temps-degc", required_argument, NULL, OPT_TEMPS},
    {"amps-mm", required_argument, NULL, OPT_AMPS},
    {"freqs-hz", required_argument, NULL, OPT_FREQS},
    {"cycles", required_argument, NULL, OPT_CYCLES},
    {"params", required_argument, NULL, OPT_PARAMS},
    {"set", required_argument, NULL, OPT_SET},
    {"out", required_argument, NULL, OPT_OUT},
    {"loops-out", required_argument, NULL, OPT_LOOPS},
    {"help", no_argument, NULL, 'h'},
    {"temps-c", optional_argument, NULL, CLI_OPT_RENAMED},
    {NULL, 0, NULL, 0},
};

static const cli_renamed_t RENAMED[] = {{"temps-c", "temps-degc"}};

static int set_field(plant_params_t *p, const char *v)
{
    char err[PLANT_ERR_MSG_SIZE];
    if (plant_params_set_text(p, v, err, sizeof err) != PLANT_OK) {
        fprintf(stderr, "%s: --set %s\n", PROG, err);
        return RIG_EXIT_USAGE;
    }
    return 0;
}

/* The last column must be finite: a NaN never reaches the table as a number. */
static bool modulus_finite(const plant_sma_modulus_t *m)
{
    return isfinite(m->Fs0_N) && isfinite(m->ks_N_m) && isfinite(m->kl_N_m) && isfinite(m->eta) &&
           isfinite(m->energy_J);
}

/* The command line's values (defaults: USAGE). */
typedef struct {
    double temps[MAXN], amps[MAXN], freqs[MAXN];
    size_t nt, na, nf;
    long cycles;
    const char *out, *loops;
    plant_params_t *p;
} args_t;

static int parse_option(int opt, const char *v, void *user)
{
    args_t *a = user;
    char err[256];
    switch (opt) {
    case OPT_TEMPS:
        return cli_list(PROG, "--temps-degc", v, ',', TEMP_MIN_DEGC, TEMP_MAX_DEGC, "degC",
                        a->temps, MAXN, &a->nt);
    case OPT_AMPS:
        return cli_list(PROG, "--amps-mm", v, ',', AMP_MIN_MM, AMP_MAX_MM, "mm", a->amps, MAXN,
                        &a->na);
    case OPT_FREQS:
        return cli_list(PROG, "--freqs-hz", v, ',', FREQ_MIN_HZ, FREQ_MAX_HZ, "Hz", a->freqs, MAXN,
                        &a->nf);
    case OPT_CYCLES:
        return cli_long(PROG, "--cycles", v, 2, 1000, &a->cycles);
    case OPT_PARAMS:
        if (plant_params_load_file(a->p, v, err, sizeof err) != PLANT_OK) {
            fprintf(stderr, "%s: %s\n", PROG, err);
            return RIG_EXIT_USAGE;
        }
        return 0;
    case OPT_SET:
        return set_field(a->p, v);
    case OPT_OUT:
        a->out = v;
        return 0;
    case OPT_LOOPS:
        a->loops = v;
        return 0;
    default: /* every option of LONG_OPTS is handled above */
        fprintf(stderr, "%s: internal error: option %d has no parser\n", PROG, opt);
        return RIG_EXIT_USAGE;
    }
}

int main(int argc, char **argv)
{
    static plant_params_t p;
    (void)plant_params_builtin(&p, "sma");
    static args_t a = {.temps = {30, 50, 70},
                       .amps = {0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0},
                       .freqs = {5, 10, 15},
                       .nt = 3,
                       .na = 7,
                       .nf = 3,
                       .cycles = 6,
                       .out = "-",
                       .loops = NULL,
                       .p = &p};
    static const char *const usage[] = {USAGE, NULL};
    static const cli_options_t options = {.prog = PROG,
                                          .optstring = ":h",
                                          .longopts = LONG_OPTS,
                                          .usage = usage,
                                          .renamed = RENAMED,
                                          .n_renamed = sizeof RENAMED / sizeof RENAMED[0],
                                          .parse = parse_option};
    int rc = cli_parse_options(&options, argc, argv, &a);
    if (rc != 0) {
        return rc;
    }
    char err[256];
    const double *temps = a.temps, *amps = a.amps, *freqs = a.freqs;
    const size_t nt = a.nt, na = a.na, nf = a.nf;
    const long cycles = a.cycles;
    const char *out = a.out, *loops = a.loops;
    if (plant_params_validate(&p, err, sizeof err) != PLANT_OK) {
        fprintf(stderr, "%s: parameters: %s\n", PROG, err);
        return RIG_EXIT_USAGE;
    }
    FILE *f = NULL, *lf = NULL;
    if (cli_output_open(PROG, "--out", out, &f) != 0) {
        return RIG_EXIT_USAGE;
    }
    if (loops != NULL && cli_output_open(PROG, "--loops-out", loops, &lf) != 0) {
        (void)cli_output_close(PROG, "--out", out, f);
        return RIG_EXIT_USAGE;
    }
    if (lf != NULL) {
        fprintf(lf, "temp_c,amp_mm,u_mm,force_N\n");
    }
    static double lu[200000], lN[200000];
    fprintf(f, "temp_c,amp_mm,freq_hz,Fs0_N,ks_N_mm,kl_N_mm,eta,energy_mJ\n");
    for (size_t it = 0; it < nt && rc == 0; it++) {
        for (size_t ia = 0; ia < na && rc == 0; ia++) {
            for (size_t jf = 0; jf < nf && rc == 0; jf++) {
                plant_sma_modulus_t m;
                size_t nl = 0;
                const bool want = (lf != NULL && jf == 0);
                if (plant_sma_complex_modulus(&p, temps[it], amps[ia] * 1e-3, freqs[jf],
                                              (int)cycles, &m, want ? lu : NULL, want ? lN : NULL,
                                              sizeof lu / sizeof lu[0], &nl) != PLANT_OK) {
                    fprintf(stderr, "%s: bad grid point T=%g A=%g f=%g\n", PROG, temps[it],
                            amps[ia], freqs[jf]);
                    rc = RIG_EXIT_USAGE;
                    break;
                }
                if (!modulus_finite(&m)) {
                    fprintf(stderr,
                            "%s: simulation error: modulus at T=%g degC A=%g mm f=%g Hz is "
                            "not finite\n",
                            PROG, temps[it], amps[ia], freqs[jf]);
                    rc = RIG_EXIT_RUNTIME;
                    break;
                }
                fprintf(f, "%.2f,%.4f,%.3f,%.5f,%.6f,%.6f,%.6f,%.6f\n", temps[it], amps[ia],
                        freqs[jf], m.Fs0_N, m.ks_N_m * 1e-3, m.kl_N_m * 1e-3, m.eta,
                        m.energy_J * 1e3);
                for (size_t k = 0; want && k < nl; k += 10) {
                    if (isfinite(lu[k]) && isfinite(lN[k])) {
                        fprintf(lf, "%.2f,%.4f,%.6f,%.6f\n", temps[it], amps[ia], lu[k] * 1e3,
                                lN[k]);
                    }
                }
            }
        }
    }
    if (loops != NULL && cli_output_close(PROG, "--loops-out", loops, lf) != 0 && rc == 0) {
        rc = RIG_EXIT_RUNTIME;
    }
    if (cli_output_close(PROG, "--out", out, f) != 0 && rc == 0) {
        rc = RIG_EXIT_RUNTIME;
    }
    return rc;
}
