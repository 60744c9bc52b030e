/* sched_csv: rig_sil's schedule tables from CSV (sched_csv.h is the manual). */
#include "sched_csv.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int fail(char *err, size_t err_size, int rc, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    if (err_size > 0) {
        (void)vsnprintf(err, err_size, fmt, ap);
    }
    va_end(ap);
    return rc;
}

static char *trim(char *c)
{
    while (*c == ' ' || *c == '\t') {
        ++c;
    }
    size_t l = strlen(c);
    while (l > 0 && (c[l - 1] == ' ' || c[l - 1] == '\t')) {
        c[--l] = '\0';
    }
    return c;
}

/* Split a line at commas into cells; returns the count or -1 if more than max. */
static int cells_of(char *line, char **cell, int max)
{
    int n = 0;
    for (char *p = line;;) {
        if (n >= max) {
            return -1;
        }
        char *comma = strchr(p, ',');
        if (comma != NULL) {
            *comma = '\0';
        }
        cell[n++] = trim(p);
        if (comma == NULL) {
            return n;
        }
        p = comma + 1;
    }
}

static int number(const char *s, double *v)
{
    char *end = NULL;
    if (s[0] == '\0') {
        return -1;
    }
    *v = strtod(s, &end);
    return (*end == '\0' && isfinite(*v)) ? 0 : -1;
}

int sched_csv_parse(const char *text, size_t len, sched_table_t *t, char *err, size_t err_size)
{
    *t = (sched_table_t){0};
    if (len > SCHED_CSV_MAX_BYTES) {
        return fail(err, err_size, -E2BIG, "larger than %u bytes", SCHED_CSV_MAX_BYTES);
    }
    int col_s = -1, col_t = -1, ncol = 0, line_no = 0;
    size_t pos = 0;
    while (pos < len) {
        ++line_no;
        size_t end = pos;
        while (end < len && text[end] != '\n') {
            ++end;
        }
        char line[SCHED_CSV_MAX_LINE + 1];
        size_t l = end - pos;
        if (l > SCHED_CSV_MAX_LINE) {
            return fail(err, err_size, -E2BIG, "line %d: longer than %d bytes", line_no,
                        SCHED_CSV_MAX_LINE);
        }
        memcpy(line, text + pos, l);
        line[l] = '\0';
        pos = end + 1;
        if (memchr(line, '\0', l) != NULL) {
            return fail(err, err_size, -EINVAL, "line %d: NUL byte", line_no);
        }
        if (l > 0 && line[l - 1] == '\r') {
            line[--l] = '\0';
        }
        char *body = trim(line);
        if (body[0] == '\0' || body[0] == '#') {
            continue;
        }
        char *cell[SCHED_CSV_MAX_COLS];
        const int nc = cells_of(body, cell, SCHED_CSV_MAX_COLS);
        if (nc < 0) {
            return fail(err, err_size, -E2BIG, "line %d: more than %d columns", line_no,
                        SCHED_CSV_MAX_COLS);
        }
        if (col_s < 0) {
            for (int i = 0; i < nc; ++i) {
                if (strcmp(cell[i], "speed_hz") == 0 && col_s < 0) {
                    col_s = i;
                } else if (strcmp(cell[i], "setpoint_degc") == 0 && col_t < 0) {
                    col_t = i;
                }
            }
            if (col_s < 0 || col_t < 0) {
                return fail(err, err_size, -EINVAL,
                            "line %d: the CSV header must name speed_hz and setpoint_degc",
                            line_no);
            }
            ncol = nc;
            continue;
        }
        double hz = 0.0, degc = 0.0;
        if (nc != ncol || number(cell[col_s], &hz) != 0 || number(cell[col_t], &degc) != 0) {
            return fail(err, err_size, -EINVAL,
                        "line %d: expected %d columns with numeric speed_hz and setpoint_degc",
                        line_no, ncol);
        }
        if (t->n >= (int)TSCHED_MAX_ENTRIES) {
            return fail(err, err_size, -E2BIG,
                        "line %d: more than %u entries (the controller holds %u)", line_no,
                        TSCHED_MAX_ENTRIES, TSCHED_MAX_ENTRIES);
        }
        if (hz < 0.0 || hz > SCHED_WIRE_SPEED_MAX_HZ || degc < SCHED_WIRE_SP_MIN_DEGC ||
            degc > SCHED_WIRE_SP_MAX_DEGC) {
            return fail(err, err_size, -ERANGE,
                        "line %d: entry %d (%g Hz, %g degC) outside the wire range 0..%g Hz, "
                        "%g..%g degC",
                        line_no, t->n, hz, degc, SCHED_WIRE_SPEED_MAX_HZ, SCHED_WIRE_SP_MIN_DEGC,
                        SCHED_WIRE_SP_MAX_DEGC);
        }
        t->mhz[t->n] = (uint16_t)llround(hz * 1000.0);
        t->cdeg[t->n] = (uint16_t)llround(degc * 100.0);
        ++t->n;
    }
    if (col_s < 0) {
        return fail(err, err_size, -EINVAL, "no CSV header (speed_hz,setpoint_degc)");
    }
    if (t->n == 0) {
        return fail(err, err_size, -EINVAL, "no entries");
    }
    return 0;
}
