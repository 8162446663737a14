/*
 * fbdsl_driver.c -- run an fbdsl-generated controller over CSV rows, with no Python.
 *
 * An example of using the generated API (NAME_step_batch, NAME_input_names, ...) from a
 * plain C program.  Build it next to the generated NAME.h / NAME.c (here koala_fb, as
 * written by `fbdsl compile rules/koala_fb.rules --target c --out DIR`):
 *
 *   cc -std=c99 -O2 -ffp-contract=off -I DIR -DFBDSL_CONTROLLER=koala_fb \
 *       fbdsl_driver.c DIR/koala_fb.c -lm -o koala_fb_driver
 *   ./koala_fb_driver < rows.csv > results.csv
 *
 * FBDSL_CONTROLLER names the controller (the prefix of its identifiers); the header is
 * FBDSL_CONTROLLER.h unless -DFBDSL_CONTROLLER_HEADER='"path/name.h"' says otherwise.
 *
 * Input (stdin): a header line naming the columns -- every controller input must appear,
 * in any order; other columns are ignored -- then one row of numbers per line.  Fields
 * are read with strtod, so nan, inf and -inf are accepted; an empty field is NaN (the
 * controller sanitizes NaN to the input's nan value).  Blank lines are skipped.
 * Output (stdout): a header with the result names, then one line per row, printed with
 * %.17g (double) or %.9g (float), enough digits to read back the exact value.
 * Exit status: 0; 2 with a message on stderr for a bad header or row (line number given).
 *
 * A controller with 'lock previous' outputs (its header defines NAME_HAS_STATE) has one
 * NAME_state: the driver initialises it once and the rows are consecutive steps.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef FBDSL_CONTROLLER
#error "define FBDSL_CONTROLLER as the controller name, e.g. -DFBDSL_CONTROLLER=koala_fb"
#endif

#define FB_CAT_(a, b) a##b
#define FB_CAT(a, b) FB_CAT_(a, b)
#define FB(suffix) FB_CAT(FBDSL_CONTROLLER, suffix)
#define FB_STR_(x) #x
#define FB_STR(x) FB_STR_(x)

#ifndef FBDSL_CONTROLLER_HEADER
#define FBDSL_CONTROLLER_HEADER FB_STR(FBDSL_CONTROLLER.h)
#endif
#include FBDSL_CONTROLLER_HEADER

#define MAX_LINE 65536
#define MAX_COLUMNS 4096

typedef FB(_real) real;

/* Split line (modified in place) at commas; strips the line end; returns the count. */
static int split(char *line, char **fields, int max_fields)
{
    int n = 0;
    char *p = line;
    line[strcspn(line, "\r\n")] = '\0';
    for (;;) {
        char *comma = strchr(p, ',');
        if (n == max_fields) {
            return -1;
        }
        fields[n++] = p;
        if (comma == NULL) {
            return n;
        }
        *comma = '\0';
        p = comma + 1;
    }
}

/* The field without surrounding blanks (modified in place). */
static char *trim(char *s)
{
    char *end;
    while (*s == ' ' || *s == '\t') {
        ++s;
    }
    end = s + strlen(s);
    while (end > s && (end[-1] == ' ' || end[-1] == '\t')) {
        *--end = '\0';
    }
    return s;
}

static int parse(const char *field, real *value)
{
    char *end;
    double v;
    if (*field == '\0') {
        *value = (real)strtod("nan", NULL);
        return 1;
    }
    v = strtod(field, &end);
    if (*end != '\0') {
        return 0;
    }
    *value = (real)v;
    return 1;
}

static void print_value(real v, int last)
{
    if (sizeof(real) == sizeof(float)) {
        printf("%.9g", (double)v);
    } else {
        printf("%.17g", (double)v);
    }
    fputs(last ? "\n" : ",", stdout);
}

int main(void)
{
    static char line[MAX_LINE];
    static char *fields[MAX_COLUMNS];
    int column_of[FB(_NUM_INPUTS) + 1];
    real values[FB(_NUM_INPUTS) + 1];
    real results[FB(_NUM_OUTPUTS) + 1];
    const real *in[FB(_NUM_INPUTS) + 1];
    real *out[FB(_NUM_OUTPUTS) + 1];
    long lineno = 1;
    int n, j, c;
#if FB(_HAS_STATE)
    FB(_state) state;
    FB(_init)(&state);
#endif

    if (fgets(line, sizeof line, stdin) == NULL) {
        fprintf(stderr, "fbdsl_driver: no header line on stdin\n");
        return 2;
    }
    n = split(line, fields, MAX_COLUMNS);
    for (j = 0; j < FB(_NUM_INPUTS); ++j) {
        column_of[j] = -1;
        for (c = 0; c < n; ++c) {
            if (strcmp(trim(fields[c]), FB(_input_names)[j]) == 0) {
                column_of[j] = c;
                break;
            }
        }
        if (column_of[j] < 0) {
            fprintf(stderr, "fbdsl_driver: line 1: no column for input '%s'\n",
                    FB(_input_names)[j]);
            return 2;
        }
        in[j] = &values[j];
    }
    for (j = 0; j < FB(_NUM_OUTPUTS); ++j) {
        out[j] = &results[j];
        fputs(FB(_output_names)[j], stdout);
        fputs(j + 1 == FB(_NUM_OUTPUTS) ? "\n" : ",", stdout);
    }
    while (fgets(line, sizeof line, stdin) != NULL) {
        ++lineno;
        if (strchr(line, '\n') == NULL && !feof(stdin)) {
            fprintf(stderr, "fbdsl_driver: line %ld: longer than %d bytes\n", lineno, MAX_LINE);
            return 2;
        }
        if (line[strspn(line, " \t\r\n")] == '\0') {
            continue;
        }
        n = split(line, fields, MAX_COLUMNS);
        for (j = 0; j < FB(_NUM_INPUTS); ++j) {
            if (column_of[j] >= n || !parse(trim(fields[column_of[j]]), &values[j])) {
                fprintf(stderr, "fbdsl_driver: line %ld: bad or missing value for '%s'\n",
                        lineno, FB(_input_names)[j]);
                return 2;
            }
        }
#if FB(_HAS_STATE)
        FB(_step_batch)(&state, 1, in, out);
#else
        FB(_step_batch)(1, in, out);
#endif
        for (j = 0; j < FB(_NUM_OUTPUTS); ++j) {
            print_value(results[j], j + 1 == FB(_NUM_OUTPUTS));
        }
    }
    return 0;
}
