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
 * The CSV reading it shares with fbdsl_fixed_driver.c is fbdsl_csv.h, next to this file.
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

#include "fbdsl_csv.h"
#include FBDSL_CONTROLLER_HEADER

typedef FB(_real) real;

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
    int n, j;
#if FB(_HAS_STATE)
    FB(_state) state;
    FB(_init)(&state);
#endif

    if (!read_header(line, MAX_LINE, fields, FB(_input_names), FB(_NUM_INPUTS), column_of,
                     "fbdsl_driver")) {
        return 2;
    }
    for (j = 0; j < FB(_NUM_INPUTS); ++j) {
        in[j] = &values[j];
    }
    for (j = 0; j < FB(_NUM_OUTPUTS); ++j) {
        out[j] = &results[j];
    }
    print_names(FB(_output_names), FB(_NUM_OUTPUTS));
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
