/* test_in2d_check.c: adapters/in2d_check.c on files that must pass, files that must not, and
 * the canonical copy netgen is given. */
#include <criterion/criterion.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../adapters/in2d_check.h"

#define HEAD "splinecurves2dv2\n5\n"
#define SQUARE_POINTS "points\n1 0 0\n2 1 0\n3 1 1\n4 0 1\n"
#define SQUARE_SEGMENTS "segments\n1 0 2 1 2\n1 0 2 2 3\n1 0 2 3 4\n1 0 2 4 1\n"

struct in2d_case {
    const char *name;
    const char *text;
    const char *refusal; /* NULL: must pass; else a substring of the message */
};

static const struct in2d_case in2d_cases[] = {
    {"square", HEAD SQUARE_POINTS SQUARE_SEGMENTS, NULL},
    {"comments and blank lines", "# a square\n\n" HEAD "points # here\n1 0 0\n2 1 0\n3 1 1\n"
     "4 0 1\n\nsegments\n1 0 2 1 2 -bc=1 # bottom\n1 0 2 2 3\n1 0 2 3 4\n1 0 2 4 1\n", NULL},
    {"crlf", "splinecurves2dv2\r\n5\r\npoints\r\n1 0 0\r\n2 1 0\r\n3 0 1\r\nsegments\r\n"
     "1 0 2 1 2\r\n1 0 2 2 3\r\n1 0 2 3 1\r\n", NULL},
    {"options", HEAD "points\n1 0 0 -maxh=0.1\n2 1 0 2\n3 0 1 -ref=2\nsegments\n"
     "1 0 2 1 2 -bc=3 -bcname=bottom -maxh=0.2\n1 0 2 2 3 1.5\n1 0 2 3 1 -ref=2\n"
     "materials\n1 steel -maxh=0.5 -quad\n", NULL},
    {"spline arc", HEAD "points\n1 0 0\n2 1 0\n3 1 1\nsegments\n1 0 2 1 2\n1 0 3 2 3 1\n",
     NULL},
    {"hole", HEAD "points\n1 0 0\n2 3 0\n3 3 3\n4 0 3\n5 1 1\n6 2 1\n7 2 2\n8 1 2\nsegments\n"
     "1 0 2 1 2\n1 0 2 2 3\n1 0 2 3 4\n1 0 2 4 1\n0 1 2 5 6\n0 1 2 6 7\n0 1 2 7 8\n0 1 2 8 5\n",
     NULL},
    {"two domains", HEAD "points\n1 0 0\n2 1 0\n3 2 0\n4 2 1\n5 1 1\n6 0 1\nsegments\n"
     "1 0 2 1 2\n2 0 2 2 3\n2 0 2 3 4\n2 0 2 4 5\n1 0 2 5 6\n1 0 2 6 1\n1 2 2 2 5\n", NULL},

    {"empty", "", "empty file"},
    {"no header", "points\n1 0 0\n", "expected 'splinecurves2dv2'"},
    {"old format", "splinecurves2dnew\n5\n", "expected 'splinecurves2dv2'"},
    {"no grading", "splinecurves2dv2\npoints\n", "grading factor"},
    {"zero grading", "splinecurves2dv2\n0\n", "grading factor"},
    {"only header", HEAD, "no points"},
    {"no segments", HEAD SQUARE_POINTS, "no segments"},
    {"unknown section", HEAD SQUARE_POINTS "curves\n", "unknown section 'curves'"},
    {"segments first", HEAD "segments\n", "out of order"},
    {"two point sections", HEAD SQUARE_POINTS SQUARE_POINTS, "second 'points'"},
    {"nan coordinate", HEAD "points\n1 nan 0\n", "not finite"},
    {"huge coordinate", HEAD "points\n1 1e300 0\n", "within 1e12"},
    {"point zero", HEAD "points\n0 0 0\n", "point number '0'"},
    {"point twice", HEAD "points\n1 0 0\n1 1 0\n", "point 1 is defined twice"},
    {"point gap", HEAD "points\n1 0 0\n2 1 0\n4 0 1\nsegments\n1 0 2 1 2\n1 0 2 2 4\n"
     "1 0 2 4 1\n", "point 3 is missing"},
    {"point option", HEAD "points\n1 0 0 -hpref\n", "unsupported option '-hpref'"},
    {"bad maxh", HEAD "points\n1 0 0 -maxh=-1\n", "needs a positive number"},
    {"tiny point maxh", HEAD "points\n1 0 0 -maxh=1e-300\n2 1 0\n3 1 1\nsegments\n"
     "1 0 2 1 2\n1 0 2 2 3\n1 0 2 3 1\n",
     "point 1: -maxh=1e-300 is below 0.0001 times the geometry's extent (1.41421"},
    {"tiny segment maxh", HEAD SQUARE_POINTS "segments\n1 0 2 1 2\n1 0 2 2 3 -maxh=1e-5\n"
     "1 0 2 3 4\n1 0 2 4 1\n", "segment 2: -maxh=1e-05 is below"},
    {"tiny domain maxh", HEAD SQUARE_POINTS SQUARE_SEGMENTS "materials\n1 m -maxh=1e-9\n",
     "domain 1: -maxh=1e-09 is below"},
    {"small maxh that fits", HEAD SQUARE_POINTS SQUARE_SEGMENTS "materials\n1 m -maxh=0.001\n",
     NULL},
    {"undefined point", HEAD SQUARE_POINTS "segments\n1 0 2 1 9\n",
     "line 9: segment 1 references point 9, which is not defined"},
    {"circle type", HEAD SQUARE_POINTS "segments\n1 0 4 1 2 3\n", "type '4' is not supported"},
    {"discrete points", HEAD SQUARE_POINTS "segments\n1 0 discretepoints 2 0 0 1 1\n",
     "type 'discretepoints'"},
    {"too few points", HEAD SQUARE_POINTS "segments\n1 0 3 1 2\n", "type 3 needs 3 points"},
    {"domain zero both", HEAD SQUARE_POINTS "segments\n0 0 2 1 2\n", "domain 0 on both sides"},
    {"same domain both", HEAD SQUARE_POINTS "segments\n1 1 2 1 2\n", "domain 1 on both sides"},
    {"zero length", HEAD "points\n1 0 0\n2 0 0\nsegments\n1 0 2 1 2\n", "same place"},
    {"copy", HEAD SQUARE_POINTS "segments\n1 0 2 1 2 -copy=3\n", "-copy="},
    {"bcname too long", HEAD SQUARE_POINTS "segments\n1 0 2 1 2 -bcname="
     "abcdefghijabcdefghijabcdefghijabcdefghijabcdefghij\n", "-bcname="},
    {"material beyond domains", HEAD SQUARE_POINTS SQUARE_SEGMENTS "materials\n2 steel\n",
     "material domain '2'"},
    {"material twice", HEAD SQUARE_POINTS SQUARE_SEGMENTS "materials\n1 a\n1 b\n",
     "domain 1 has two materials"},
    {"material tensor", HEAD SQUARE_POINTS SQUARE_SEGMENTS "materials\n1 a -tensor\n",
     "unsupported option '-tensor'"},
    {"open boundary", HEAD SQUARE_POINTS "segments\n1 0 2 1 2\n1 0 2 2 3\n1 0 2 3 4\n",
     "boundary of domain 1 is not closed"},
    {"clockwise", HEAD SQUARE_POINTS "segments\n0 1 2 1 2\n0 1 2 2 3\n0 1 2 3 4\n0 1 2 4 1\n",
     "runs clockwise"},
    {"domain without boundary", HEAD SQUARE_POINTS "segments\n2 0 2 1 2\n2 0 2 2 3\n"
     "2 0 2 3 4\n2 0 2 4 1\n", "domain 1 (of 1..2) has no boundary"},
    {"binary", "splinecurves2dv2\n\x01\x02\n", "binary data"},
    {"too many items", HEAD "points\n1 0 0 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15\n",
     "more than 16 items"},
};

static char dir[64];

static void make_dir(void)
{
    snprintf(dir, sizeof dir, "/tmp/meshtune-test-in2d-XXXXXX");
    cr_assert_not_null(mkdtemp(dir));
}

static void remove_dir(void)
{
    rmdir(dir);
}

/* Writes text to a file in dir, checks it, and returns the canonical copy (malloc'd) or NULL
 * with the message in err. */
static char *check_text(const char *name, const char *text, char *err, size_t errlen)
{
    char path[256];
    snprintf(path, sizeof path, "%s/%s.in2d", dir, name);
    FILE *f = fopen(path, "w");
    cr_assert_not_null(f);
    fputs(text, f);
    fclose(f);
    char *copy = NULL;
    size_t len = 0;
    FILE *out = open_memstream(&copy, &len);
    cr_assert_not_null(out);
    int rc = in2d_check(path, out, err, errlen);
    fclose(out);
    unlink(path);
    if (rc == 0)
        return copy;
    cr_expect(strstr(err, path) != NULL, "%s: message '%s' does not name the file", name, err);
    free(copy);
    return NULL;
}

Test(in2d_check, cases, .init = make_dir, .fini = remove_dir)
{
    for (size_t i = 0; i < sizeof in2d_cases / sizeof in2d_cases[0]; i++) {
        const struct in2d_case *c = &in2d_cases[i];
        char err[512] = "";
        char name[32];
        snprintf(name, sizeof name, "case%zu", i);
        char *copy = check_text(name, c->text, err, sizeof err);
        if (!c->refusal) {
            cr_expect_not_null(copy, "%s refused: %s", c->name, err);
        } else {
            cr_expect_null(copy, "%s accepted", c->name);
            cr_expect(strstr(err, c->refusal) != NULL, "%s: '%s' lacks '%s'", c->name, err,
                      c->refusal);
        }
        free(copy);
    }
}

/* netgen's reader loops forever at end of file inside the segments section and reads one
 * materials line per domain: the copy always ends with `end` and lists every domain. */
Test(in2d_check, canonical_copy, .init = make_dir, .fini = remove_dir)
{
    char err[512];
    char *copy = check_text("square", "# comment\n" HEAD SQUARE_POINTS
                            "segments\n1 0 2 1 2 -bc=1 -bcname=bottom\n1 0 2 2 3\n1 0 2 3 4\n"
                            "1 0 2 4 1\n", err, sizeof err);
    cr_assert_not_null(copy, "%s", err);
    cr_expect_str_eq(copy, "splinecurves2dv2\n5\npoints\n1 0 0\n2 1 0\n3 1 1\n4 0 1\n"
                     "segments\n1 0 2 1 2 -bc=1 -bcname=bottom\n1 0 2 2 3\n1 0 2 3 4\n"
                     "1 0 2 4 1\nend\n");
    free(copy);

    copy = check_text("two", HEAD "points\n1 0 0\n2 1 0\n3 2 0\n4 2 1\n5 1 1\n6 0 1\n"
                      "segments\n1 0 2 1 2\n2 0 2 2 3\n2 0 2 3 4\n2 0 2 4 5\n1 0 2 5 6\n"
                      "1 0 2 6 1\n1 2 2 2 5\nmaterials\n2 copper -maxh=0.25\n", err,
                      sizeof err);
    cr_assert_not_null(copy, "%s", err);
    cr_expect(strstr(copy, "materials\n1 domain1\n2 copper -maxh=0.25\nend\n") != NULL,
              "copy:\n%s", copy);
    free(copy);

    /* A point's plain refinement number becomes -ref=, as netgen reads it. */
    copy = check_text("ref", HEAD "points\n1 0 0 2.5\n2 1 0\n3 0 1\nsegments\n1 0 2 1 2\n"
                      "1 0 2 2 3\n1 0 2 3 1\n", err, sizeof err);
    cr_assert_not_null(copy, "%s", err);
    cr_expect(strstr(copy, "\n1 0 0 -ref=2.5\n") != NULL, "copy:\n%s", copy);
    free(copy);
}
