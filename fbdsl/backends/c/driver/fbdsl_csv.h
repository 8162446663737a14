/*
 * fbdsl_csv.h -- the CSV side both standalone drivers share (fbdsl_driver.c for double and
 * float controllers, fbdsl_fixed_driver.c for fixed-point ones): the macros naming the
 * controller's identifiers, splitting a line at commas, trimming a field, reading the
 * header line into each input's column, and printing the result names.
 *
 * Not a library: static functions that each driver #includes (after checking that
 * FBDSL_CONTROLLER is defined), found next to the driver, so a driver still builds as one
 * file plus the generated unit (cc ... fbdsl_driver.c DIR/NAME.c).  No floating point here:
 * the fixed-point driver stays integer-only.
 */
#ifndef FBDSL_CSV_H
#define FBDSL_CSV_H

#include <stdio.h>
#include <string.h>

/* FB(_step_batch) is the controller's NAME_step_batch (NAME = FBDSL_CONTROLLER). */
#define FB_CAT_(a, b) a##b
#define FB_CAT(a, b) FB_CAT_(a, b)
#define FB(suffix) FB_CAT(FBDSL_CONTROLLER, suffix)
#define FB_STR_(x) #x
#define FB_STR(x) FB_STR_(x)

#ifndef FBDSL_CONTROLLER_HEADER
#define FBDSL_CONTROLLER_HEADER FB_STR(FBDSL_CONTROLLER.h)
#endif

#define MAX_LINE 65536
#define MAX_COLUMNS 4096

/* Split line (modified in place) at commas; strips the line end; returns the count, or -1
   for more than max_fields fields. */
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

/* Read the header line from stdin into line[size] (split into fields[MAX_COLUMNS]) and
   set column_of[j] to the column named names[j], for each of the count inputs.  Returns 1,
   or 0 after a message on stderr (prefixed "program: ") when there is no header line or
   an input has no column. */
static int read_header(char *line, int size, char **fields, const char *const *names,
                       int count, int *column_of, const char *program)
{
    int n, j, c;
    if (fgets(line, size, stdin) == NULL) {
        fprintf(stderr, "%s: no header line on stdin\n", program);
        return 0;
    }
    n = split(line, fields, MAX_COLUMNS);
    for (j = 0; j < count; ++j) {
        column_of[j] = -1;
        for (c = 0; c < n; ++c) {
            if (strcmp(trim(fields[c]), names[j]) == 0) {
                column_of[j] = c;
                break;
            }
        }
        if (column_of[j] < 0) {
            fprintf(stderr, "%s: line 1: no column for input '%s'\n", program, names[j]);
            return 0;
        }
    }
    return 1;
}

/* The output's header line: the count names, comma-separated. */
static void print_names(const char *const *names, int count)
{
    int j;
    for (j = 0; j < count; ++j) {
        fputs(names[j], stdout);
        fputs(j + 1 == count ? "\n" : ",", stdout);
    }
}

#endif /* FBDSL_CSV_H */
