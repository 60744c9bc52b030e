/*
 * cli_args: checked command-line numbers, checked outputs and the one exit-code table of every
 * program of the rig (the C programs and the Python CLI `rig` use the same numbers; README.md
 * "Exit status").
 *
 * Every parser takes the program name and the option name, so its one-line error names both:
 *   rig_sil: --duration-s: '1e12' is outside [0.001, 1e+06] s
 * Numbers are finite decimal floating-point or integer text with nothing after them (no empty
 * text, no "2garbage", no nan/inf). Ranges are closed intervals [min, max]; the caller documents
 * them in its --help.
 *
 * Errors: functions return 0 or a negative errno code (the project's one scheme):
 *   -EINVAL  not a number of the wanted kind (the message says what was expected)
 *   -ERANGE  a number outside its range
 *   -E2BIG   more list items than the caller's array holds
 *   other -errno from the C library (opening or writing an output)
 * The message goes to stderr; a program then exits with RIG_EXIT_USAGE (arguments) or
 * RIG_EXIT_RUNTIME (a write that failed).
 */
#ifndef CLI_ARGS_H
#define CLI_ARGS_H

#include <getopt.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

/* ---- the exit-code table (README.md "Exit status"; rig_host.errors holds the same) ---- */
#define RIG_EXIT_OK            0 /* done; for the long-running programs: stopped by signal */
#define RIG_EXIT_CHECKS_FAILED 1 /* ran, but a check it was asked to judge failed (--strict) */
#define RIG_EXIT_USAGE         2 /* bad input: argument, file, field, parameter; nothing ran */
#define RIG_EXIT_RUNTIME                                                                           \
    3                               /* failed while running: NaN in a simulation, bus or device    \
                                       gone, a write that failed, a tool it ran failed */
#define RIG_EXIT_INPUT_PROBLEMS 4   /* results written, but the input had problems (listed) */
#define RIG_EXIT_INTERRUPTED    130 /* interrupted (SIGINT) before it was done */

/** One field of a colon-separated tuple: its name (for messages), range and unit. */
typedef struct {
    const char *name; /**< e.g. "set-point A" */
    double min, max;  /**< closed range */
    const char *unit; /**< e.g. "degC", "" for none */
} cli_field_t;

/** A finite number in [min, max] (unit for the message, may be ""). */
int cli_double(const char *prog, const char *opt, const char *text, double min, double max,
               const char *unit, double *out);

/** A decimal (or 0x hex) integer in [min, max], no sign for unsigned. */
int cli_u64(const char *prog, const char *opt, const char *text, uint64_t min, uint64_t max,
            uint64_t *out);
int cli_long(const char *prog, const char *opt, const char *text, long min, long max, long *out);

/** Exactly n numbers separated by `sep`, field i in fields[i]'s range. */
int cli_tuple(const char *prog, const char *opt, const char *text, char sep, size_t n,
              const cli_field_t *fields, double *out);

/** 1..cap numbers separated by `sep`, each in [min, max]; *n their count. */
int cli_list(const char *prog, const char *opt, const char *text, char sep, double min, double max,
             const char *unit, double *out, size_t cap, size_t *n);

/** Quiet forms for text inside a larger argument (no message): 0, -EINVAL or -ERANGE. */
int cli_parse_double(const char *text, double min, double max, double *out);

/** After getopt_long returned '?' or ':' (optstring starting with ':', opterr = 0): one line
 * naming the argument ("unknown option" / "missing value"). Returns RIG_EXIT_USAGE. */
int cli_getopt_error(const char *prog, int opt, char *const *argv, int next_index);

/** An option that has a new name (README.md "Flag names"): it is refused, never taken as an
 * alias. A program lists each old name in its getopt_long table with val CLI_OPT_RENAMED and
 * optional_argument (so "--old=V" and "--old V" both reach the refusal), and the pairs in a
 * table of its own. */
typedef struct {
    const char *old_name; /**< without the dashes, e.g. "temp-c" */
    const char *new_name; /**< e.g. "temp-degc" */
} cli_renamed_t;
#define CLI_OPT_RENAMED 0x7fff

/** After getopt_long returned CLI_OPT_RENAMED for the option named old_name: one line
 * "prog: --temp-c is now --temp-degc (see prog --help)". Returns RIG_EXIT_USAGE. */
int cli_renamed_error(const char *prog, const char *old_name, const cli_renamed_t *renamed,
                      size_t n);

/** A program's command line, for cli_parse_options. */
typedef struct {
    const char *prog;              /**< for messages */
    const char *optstring;         /**< getopt_long's, starting with ':' (e.g. ":c:h") */
    const struct option *longopts; /**< "help" maps to 'h'; old names to CLI_OPT_RENAMED */
    const char *const *usage;      /**< texts printed by -h/--help, NULL-terminated */
    const cli_renamed_t *renamed;  /**< the old names of longopts, may be NULL */
    size_t n_renamed;
    /** One option: 0, a negative errno after a message, or an exit status after a message. */
    int (*parse)(int opt, const char *value, void *user);
    bool positional; /**< leave the arguments after the options to the caller */
} cli_options_t;

/** getopt_long over argv with the one error style: -h/--help prints the usage and exits 0;
 * an unknown option, a missing value, an old name (cli_renamed_error), an option parse()
 * refuses and, unless o->positional, an argument after the options are one line and give
 * RIG_EXIT_USAGE. Returns 0 (optind is then the first positional argument) or the exit status
 * (RIG_EXIT_USAGE, or parse()'s own positive status). */
int cli_parse_options(const cli_options_t *o, int argc, char **argv, void *user);

/** Open an output: "-" is stdout. On failure a message naming opt and path, -errno. */
int cli_output_open(const char *prog, const char *opt, const char *path, FILE **f);

/** Flush and close (stdout is flushed only): any earlier or present write error (disk full,
 * /dev/full, a closed pipe) gives a message naming opt and path and -errno (-EIO when the
 * stream does not say). */
int cli_output_close(const char *prog, const char *opt, const char *path, FILE *f);

#endif /* CLI_ARGS_H */
