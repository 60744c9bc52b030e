/* cli_args: checked command-line numbers and outputs (cli_args.h is the manual). */
#include "cli_args.h"

#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

static void say(const char *prog, const char *opt, const char *text, const char *why)
{
    fprintf(stderr, "%s: %s: '%s' %s\n", prog, opt, text, why);
}

int cli_parse_double(const char *text, double min, double max, double *out)
{
    if (text == NULL || text[0] == '\0') {
        return -EINVAL;
    }
    char *end = NULL;
    errno = 0;
    const double v = strtod(text, &end);
    if (end == text || *end != '\0' || !isfinite(v) || (errno == ERANGE && fabs(v) > 1.0)) {
        return -EINVAL; /* empty, trailing text, nan/inf, overflow */
    }
    if (!(v >= min && v <= max)) {
        return -ERANGE;
    }
    *out = v;
    return 0;
}

static void say_range(const char *prog, const char *opt, const char *text, double min, double max,
                      const char *unit, int rc)
{
    char why[160];
    const char *sp = (unit != NULL && unit[0] != '\0') ? " " : "";
    if (rc == -EINVAL) {
        snprintf(why, sizeof why, "is not a number (expected one in [%g, %g]%s%s)", min, max, sp,
                 unit ? unit : "");
    } else {
        snprintf(why, sizeof why, "is outside [%g, %g]%s%s", min, max, sp, unit ? unit : "");
    }
    say(prog, opt, text, why);
}

int cli_double(const char *prog, const char *opt, const char *text, double min, double max,
               const char *unit, double *out)
{
    const int rc = cli_parse_double(text, min, max, out);
    if (rc != 0) {
        say_range(prog, opt, text ? text : "", min, max, unit, rc);
    }
    return rc;
}

int cli_u64(const char *prog, const char *opt, const char *text, uint64_t min, uint64_t max,
            uint64_t *out)
{
    char why[128];
    char *end = NULL;
    errno = 0;
    const int digit = text != NULL && text[0] >= '0' && text[0] <= '9';
    const unsigned long long v = digit ? strtoull(text, &end, 0) : 0ull;
    if (!digit || *end != '\0' || errno != 0) {
        snprintf(why, sizeof why, "is not an integer in [%" PRIu64 ", %" PRIu64 "]", min, max);
        say(prog, opt, text ? text : "", why);
        return -EINVAL;
    }
    if (v < min || v > max) {
        snprintf(why, sizeof why, "is outside [%" PRIu64 ", %" PRIu64 "]", min, max);
        say(prog, opt, text, why);
        return -ERANGE;
    }
    *out = (uint64_t)v;
    return 0;
}

int cli_long(const char *prog, const char *opt, const char *text, long min, long max, long *out)
{
    char why[128];
    char *end = NULL;
    errno = 0;
    const long v = (text != NULL && text[0] != '\0') ? strtol(text, &end, 10) : 0;
    if (text == NULL || text[0] == '\0' || *end != '\0' || errno != 0) {
        snprintf(why, sizeof why, "is not an integer in [%ld, %ld]", min, max);
        say(prog, opt, text ? text : "", why);
        return -EINVAL;
    }
    if (v < min || v > max) {
        snprintf(why, sizeof why, "is outside [%ld, %ld]", min, max);
        say(prog, opt, text, why);
        return -ERANGE;
    }
    *out = v;
    return 0;
}

/* Split text at sep into at most cap pieces of buf (copied); returns the count or -E2BIG. */
static int split(const char *text, char sep, char *buf, size_t buf_size, char **piece, size_t cap)
{
    const size_t len = strlen(text);
    if (len >= buf_size) {
        return -E2BIG;
    }
    memcpy(buf, text, len + 1);
    size_t n = 0;
    char *p = buf;
    for (;;) {
        if (n >= cap) {
            return -E2BIG;
        }
        piece[n++] = p;
        char *s = strchr(p, sep);
        if (s == NULL) {
            break;
        }
        *s = '\0';
        p = s + 1;
    }
    return (int)n;
}

#define CLI_MAX_PIECES 64

int cli_tuple(const char *prog, const char *opt, const char *text, char sep, size_t n,
              const cli_field_t *fields, double *out)
{
    char buf[512], why[200];
    char *piece[CLI_MAX_PIECES];
    const int got = split(text, sep, buf, sizeof buf, piece, CLI_MAX_PIECES);
    if (got != (int)n) {
        size_t k = 0;
        k += (size_t)snprintf(why, sizeof why, "is not ");
        for (size_t i = 0; i < n && k < sizeof why; i++) {
            k += (size_t)snprintf(why + k, sizeof why - k, "%s%s", i ? (char[]){sep, 0} : "",
                                  fields[i].name);
        }
        say(prog, opt, text, why);
        return -EINVAL;
    }
    for (size_t i = 0; i < n; i++) {
        const cli_field_t *f = &fields[i];
        const int rc = cli_parse_double(piece[i], f->min, f->max, &out[i]);
        if (rc != 0) {
            const char *sp = (f->unit && f->unit[0]) ? " " : "";
            snprintf(why, sizeof why, "%s '%s' %s [%g, %g]%s%s", f->name, piece[i],
                     rc == -EINVAL ? "is not a number in" : "is outside", f->min, f->max, sp,
                     f->unit ? f->unit : "");
            fprintf(stderr, "%s: %s: '%s': %s\n", prog, opt, text, why);
            return rc;
        }
    }
    return 0;
}

int cli_list(const char *prog, const char *opt, const char *text, char sep, double min, double max,
             const char *unit, double *out, size_t cap, size_t *n)
{
    char buf[1024], why[160];
    char *piece[CLI_MAX_PIECES];
    const size_t limit = cap < CLI_MAX_PIECES ? cap : CLI_MAX_PIECES;
    const int got = split(text, sep, buf, sizeof buf, piece, limit);
    if (got < 0) {
        snprintf(why, sizeof why, "has more than %zu items", limit);
        say(prog, opt, text, why);
        return -E2BIG;
    }
    for (int i = 0; i < got; i++) {
        const int rc = cli_parse_double(piece[i], min, max, &out[i]);
        if (rc != 0) {
            const char *sp = (unit && unit[0]) ? " " : "";
            snprintf(why, sizeof why, "item %d '%s' %s [%g, %g]%s%s", i + 1, piece[i],
                     rc == -EINVAL ? "is not a number in" : "is outside", min, max, sp,
                     unit ? unit : "");
            fprintf(stderr, "%s: %s: '%s': %s\n", prog, opt, text, why);
            return rc;
        }
    }
    *n = (size_t)got;
    return 0;
}

int cli_output_open(const char *prog, const char *opt, const char *path, FILE **f)
{
    if (strcmp(path, "-") == 0) {
        *f = stdout;
        return 0;
    }
    *f = fopen(path, "w");
    if (*f == NULL) {
        const int e = errno ? errno : EIO;
        fprintf(stderr, "%s: %s %s: %s\n", prog, opt, path, strerror(e));
        return -e;
    }
    return 0;
}

int cli_output_close(const char *prog, const char *opt, const char *path, FILE *f)
{
    if (f == NULL) {
        return 0;
    }
    errno = 0;
    int e = 0;
    if (fflush(f) != 0) {
        e = errno ? errno : EIO;
    }
    if (ferror(f) && e == 0) {
        e = EIO;
    }
    if (f != stdout && fclose(f) != 0 && e == 0) {
        e = errno ? errno : EIO;
    }
    if (e != 0) {
        fprintf(stderr, "%s: %s %s: write failed: %s\n", prog, opt, path, strerror(e));
        return -e;
    }
    return 0;
}

int cli_renamed_error(const char *prog, const char *old_name, const cli_renamed_t *renamed,
                      size_t n)
{
    for (size_t i = 0; i < n; ++i) {
        if (strcmp(renamed[i].old_name, old_name) == 0) {
            fprintf(stderr, "%s: --%s is now --%s (see %s --help)\n", prog, old_name,
                    renamed[i].new_name, prog);
            return RIG_EXIT_USAGE;
        }
    }
    fprintf(stderr, "%s: '--%s': unknown option (see %s --help)\n", prog, old_name, prog);
    return RIG_EXIT_USAGE;
}

int cli_parse_options(const cli_options_t *o, int argc, char **argv, void *user)
{
    opterr = 0; /* our own one-line messages */
    optind = 1;
    int opt;
    int index = -1;
    while ((opt = getopt_long(argc, argv, o->optstring, o->longopts, &index)) != -1) {
        if (opt == 'h') {
            for (const char *const *u = o->usage; *u != NULL; ++u) {
                fputs(*u, stdout);
            }
            exit(RIG_EXIT_OK);
        }
        if (opt == '?' || opt == ':') {
            return cli_getopt_error(o->prog, opt, argv, optind);
        }
        if (opt == CLI_OPT_RENAMED) {
            return cli_renamed_error(o->prog, o->longopts[index].name, o->renamed, o->n_renamed);
        }
        const int rc = o->parse(opt, optarg, user);
        if (rc != 0) {
            return rc < 0 ? RIG_EXIT_USAGE : rc;
        }
        index = -1;
    }
    if (!o->positional && optind < argc) {
        fprintf(stderr, "%s: '%s': unexpected argument (see %s --help)\n", o->prog, argv[optind],
                o->prog);
        return RIG_EXIT_USAGE;
    }
    return 0;
}

int cli_getopt_error(const char *prog, int opt, char *const *argv, int next_index)
{
    const char *arg = next_index > 0 ? argv[next_index - 1] : "?";
    if (opt == ':') {
        fprintf(stderr, "%s: %s: missing value (see %s --help)\n", prog, arg, prog);
    } else {
        fprintf(stderr, "%s: '%s': unknown option (see %s --help)\n", prog, arg, prog);
    }
    return RIG_EXIT_USAGE;
}
