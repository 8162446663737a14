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
 */
#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef FBDSL_CONTROLLER
#error "define FBDSL_CONTROLLER as the controller prefix, e.g. -DFBDSL_CONTROLLER=koala_fb_fixed"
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

static const char *trim(char *s)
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
    int n, j, c;
#ifdef FBDSL_STATEFUL
    FB(_state) state;
    FB(_init)(&state);
#endif

    if (fgets(line, sizeof line, stdin) == NULL) {
        fprintf(stderr, "fbdsl_fixed_driver: no header line on stdin\n");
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
            fprintf(stderr, "fbdsl_fixed_driver: line 1: no column for input '%s'\n",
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
