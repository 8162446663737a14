/*
 * fbdsl_fixed_driver.c -- run an fbdsl fixed-point controller over CSV rows of integers.
 *
 * The integer-only counterpart of fbdsl_driver.c, for targets without an FPU (it uses no
 * floating point either, so a cross-compiled binary runs under emulation unchanged).
 * Build it next to the generated NAME_fixed.h / NAME_fixed.c (here koala_fb, as written by
 * `fbdsl compile rules/koala_fb.rules --target c --real fixed --out DIR`):
 *
 *   cc -std=c99 -O2 -I DIR -DFBDSL_CONTROLLER=koala_fb_fixed \
 *       fbdsl_fixed_driver.c DIR/koala_fb_fixed.c -o koala_fb_fixed_driver
 *   ./koala_fb_fixed_driver < rows.csv > results.csv
 *
 * Input (stdin): a header line naming the columns (every controller input must appear, in
 * any order; other columns are ignored), then one row of decimal integers per line: each
 * input in its documented format (NAME_input_frac).  Values beyond the int32_t range
 * saturate.  Output (stdout): the result names, then one line of integers per row
 * (results in their formats, NAME_output_frac).  With an argument N, each row is
 * evaluated N times (the results printed once): for instruction counts per step.
 * A switching controller (NAME_state, NAME_init): build with -DFBDSL_STATEFUL; the rows
 * are then consecutive steps of one machine (initialized once; N must be 1).
 * Exit status: 0; 2 with a message on stderr for a bad header or row.
 * The CSV reading it shares with fbdsl_driver.c is fbdsl_csv.h, next to this file.
 */
#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef FBDSL_CONTROLLER
#error "define FBDSL_CONTROLLER as the controller prefix, e.g. -DFBDSL_CONTROLLER=koala_fb_fixed"
#endif

#include "fbdsl_csv.h"
#include FBDSL_CONTROLLER_HEADER

static int parse(const char *field, int32_t *value)
{
    char *end;
    long v;
    while (*field == ' ' || *field == '\t') {
        ++field;
    }
    errno = 0;
    v = strtol(field, &end, 10);
    if (end == field) {
        return 0;
    }
    while (*end == ' ' || *end == '\t') {
        ++end;
    }
    if (*end != '\0') {
        return 0;
    }
    if (v > (long)INT32_MAX) {
        v = (long)INT32_MAX;
    } else if (v < (long)INT32_MIN) {
        v = (long)INT32_MIN;
    }
    *value = (int32_t)v;
    return 1;
}

int main(int argc, char **argv)
{
    static char line[MAX_LINE];
    static char *fields[MAX_COLUMNS];
    int column_of[FB(_NUM_INPUTS) + 1];
    int32_t values[FB(_NUM_INPUTS) + 1];
    int32_t results[FB(_NUM_OUTPUTS) + 1];
    const int32_t *in[FB(_NUM_INPUTS) + 1];
    int32_t *out[FB(_NUM_OUTPUTS) + 1];
    long lineno = 1, repeat = argc > 1 ? strtol(argv[1], NULL, 10) : 1, r;
    int n, j;
#ifdef FBDSL_STATEFUL
    FB(_state) state;
    FB(_init)(&state);
#endif

    if (!read_header(line, MAX_LINE, fields, FB(_input_names), FB(_NUM_INPUTS), column_of,
                     "fbdsl_fixed_driver")) {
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
        if (line[strspn(line, " \t\r\n")] == '\0') {
            continue;
        }
        n = split(line, fields, MAX_COLUMNS);
        for (j = 0; j < FB(_NUM_INPUTS); ++j) {
            if (column_of[j] >= n || !parse(fields[column_of[j]], &values[j])) {
                fprintf(stderr, "fbdsl_fixed_driver: line %ld: bad or missing value for '%s'\n",
                        lineno, FB(_input_names)[j]);
                return 2;
            }
        }
        for (r = 0; r < repeat; ++r) {
#ifdef FBDSL_STATEFUL
            FB(_step_batch)(1, &state, in, out);
#else
            FB(_step_batch)(1, in, out);
#endif
        }
        for (j = 0; j < FB(_NUM_OUTPUTS); ++j) {
            printf("%ld%s", (long)results[j], j + 1 == FB(_NUM_OUTPUTS) ? "\n" : ",");
        }
    }
    return 0;
}
