/* in2d_check.c: strict reading of .in2d files and the canonical copy handed to netgen.
 *
 * netgen's splinecurves2dv2 reader trusts its input: tokens go into fixed char[50]/char[100]
 * buffers with `>>`, point numbers index arrays unchecked, a points section with a gap in its
 * numbering reads past its array, a file that ends inside the segments section loops forever,
 * and a boundary that is open or wrongly oriented makes the mesher advance its front forever.
 * So netgen never reads a submitted file: in2d_parse() reads a strict subset of the format,
 * checks it, and in2d_write() hands netgen a canonical copy of exactly what was checked.
 *
 * The subset, one item per line, `#` starts a comment:
 *   splinecurves2dv2
 *   <grading factor>                      (netgen's elto0, > 0)
 *   points
 *   <nr> <x> <y> [<ref>] [-ref=R] [-maxh=H]           nr: exactly 1..N, each once
 *   segments
 *   <left> <right> 2 <p1> <p2>        [<ref>] [-bc=N] [-bcname=NAME] [-maxh=H] [-ref=R]
 *   <left> <right> 3 <p1> <p2> <p3>   (rational quadratic spline, p2 the control point)
 *   materials                                          (optional)
 *   <domain> <name> [-maxh=H] [-quad]
 */
#include "in2d_check.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "../mesh/mesh.h"

#define IN2D_MAX_BYTES (8u << 20)
#define IN2D_MAX_ITEMS 1000000
#define IN2D_MAX_NAME 40

struct in2d_point {
    double x, y;
    double ref, maxh; /* 0: flag absent */
    int defined;
};

struct in2d_segment {
    int left, right, type; /* type 2: line, 3: spline */
    int p[3];
    double ref, maxh;
    int bc; /* 0: absent */
    char bcname[IN2D_MAX_NAME + 1];
};

struct in2d_material {
    char name[IN2D_MAX_NAME + 1]; /* "" if not listed */
    double maxh;
    int quad;
};

struct in2d {
    double elto0;
    struct in2d_point *points; /* [1..npoints] used, [0] unused */
    int npoints, cap_points;
    struct in2d_segment *segments;
    int nsegments, cap_segments;
    int ndomains;
    struct in2d_material *materials; /* [1..ndomains] if has_materials */
    int has_materials;
};

static void in2d_free(struct in2d *g)
{
    free(g->points);
    free(g->segments);
    free(g->materials);
    memset(g, 0, sizeof *g);
}

/* Error helper: "<path> line N: <message>". */
static int in2d_fail(char *err, size_t errlen, const char *path, int line, const char *fmt, ...)
    __attribute__((format(printf, 5, 6)));
static int in2d_fail(char *err, size_t errlen, const char *path, int line, const char *fmt, ...)
{
    char msg[256];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (line > 0)
        snprintf(err, errlen, "%s line %d: %s", path, line, msg);
    else
        snprintf(err, errlen, "%s: %s", path, msg);
    return MESH_EINVAL;
}

static int parse_real(const char *s, double *out)
{
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (end == s || *end || errno == ERANGE || !isfinite(v))
        return -1;
    *out = v;
    return 0;
}

static int parse_int(const char *s, int *out)
{
    char *end;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (end == s || *end || errno == ERANGE || v < INT32_MIN || v > INT32_MAX)
        return -1;
    *out = (int)v;
    return 0;
}

static int is_name(const char *s)
{
    size_t n = strlen(s);
    if (n == 0 || n > IN2D_MAX_NAME || !isalpha((unsigned char)s[0]))
        return 0;
    for (size_t i = 0; i < n; i++)
        if (!isalnum((unsigned char)s[i]) && s[i] != '_' && s[i] != '.' && s[i] != '-')
            return 0;
    return 1;
}

/* A positive length or factor given as a flag value ("-maxh=0.1"). */
static int flag_positive(const char *tok, const char *name, double *out)
{
    size_t n = strlen(name);
    if (strncmp(tok, name, n) != 0 || tok[n] != '=')
        return 0;
    double v;
    if (parse_real(tok + n + 1, &v) < 0 || !(v > 0) || v > 1e12)
        return -1;
    *out = v;
    return 1;
}

#define MAX_TOKENS 16

/* Splits a line in place into whitespace-separated tokens, dropping a `#` comment. Returns the
 * count, or -1 if there are more than MAX_TOKENS. */
static int tokenize(char *line, char **tok)
{
    char *hash = strchr(line, '#');
    if (hash)
        *hash = 0;
    int n = 0;
    for (char *p = line;;) {
        while (*p && isspace((unsigned char)*p))
            p++;
        if (!*p)
            return n;
        if (n == MAX_TOKENS)
            return -1;
        tok[n++] = p;
        while (*p && !isspace((unsigned char)*p))
            p++;
        if (*p)
            *p++ = 0;
    }
}

static int grow(void **arr, int *cap, int need, size_t size)
{
    if (need < *cap)
        return 0;
    int ncap = *cap ? *cap * 2 : 64;
    while (ncap <= need)
        ncap *= 2;
    void *n = realloc(*arr, (size_t)ncap * size);
    if (!n)
        return MESH_ENOMEM;
    memset((char *)n + (size_t)*cap * size, 0, (size_t)(ncap - *cap) * size);
    *arr = n;
    *cap = ncap;
    return 0;
}

static int parse_point(struct in2d *g, char **tok, int ntok, const char *path, int line,
                       char *err, size_t errlen)
{
    int nr;
    double x, y, ref = 0, maxh = 0;
    if (ntok < 3)
        return in2d_fail(err, errlen, path, line, "a point needs a number, x and y");
    if (parse_int(tok[0], &nr) < 0 || nr < 1 || nr > IN2D_MAX_ITEMS)
        return in2d_fail(err, errlen, path, line, "point number '%s' is not in 1..%d", tok[0],
                         IN2D_MAX_ITEMS);
    if (parse_real(tok[1], &x) < 0 || parse_real(tok[2], &y) < 0 || fabs(x) > 1e12 ||
        fabs(y) > 1e12)
        return in2d_fail(err, errlen, path, line, "point %d: coordinates '%s %s' are not finite "
                         "numbers within 1e12", nr, tok[1], tok[2]);
    for (int i = 3; i < ntok; i++) {
        int r;
        if (i == 3 && tok[i][0] != '-') {
            if (parse_real(tok[i], &ref) < 0 || !(ref > 0))
                return in2d_fail(err, errlen, path, line, "point %d: refinement factor '%s' is "
                                 "not a positive number", nr, tok[i]);
        } else if ((r = flag_positive(tok[i], "-ref", &ref)) != 0 ||
                   (r = flag_positive(tok[i], "-maxh", &maxh)) != 0) {
            if (r < 0)
                return in2d_fail(err, errlen, path, line, "point %d: '%s' needs a positive "
                                 "number", nr, tok[i]);
        } else {
            return in2d_fail(err, errlen, path, line, "point %d: unsupported option '%s' "
                             "(points take -ref= and -maxh=)", nr, tok[i]);
        }
    }
    if (grow((void **)&g->points, &g->cap_points, nr, sizeof *g->points) < 0)
        return in2d_fail(err, errlen, path, 0, "out of memory");
    if (g->points[nr].defined)
        return in2d_fail(err, errlen, path, line, "point %d is defined twice", nr);
    g->points[nr] = (struct in2d_point){x, y, ref, maxh, 1};
    if (nr > g->npoints)
        g->npoints = nr;
    return 0;
}

static int parse_segment(struct in2d *g, char **tok, int ntok, const char *path, int line,
                         char *err, size_t errlen)
{
    struct in2d_segment s = {0};
    int n = g->nsegments + 1;
    if (ntok < 5)
        return in2d_fail(err, errlen, path, line, "a segment needs: left domain, right domain, "
                         "type, points");
    if (parse_int(tok[0], &s.left) < 0 || parse_int(tok[1], &s.right) < 0 || s.left < 0 ||
        s.right < 0 || s.left > 10000 || s.right > 10000)
        return in2d_fail(err, errlen, path, line, "segment %d: domains '%s %s' are not numbers "
                         "in 0..10000", n, tok[0], tok[1]);
    if (s.left == 0 && s.right == 0)
        return in2d_fail(err, errlen, path, line, "segment %d has domain 0 on both sides", n);
    if (s.left == s.right)
        return in2d_fail(err, errlen, path, line, "segment %d has domain %d on both sides", n,
                         s.left);
    if (strcmp(tok[2], "2") == 0)
        s.type = 2;
    else if (strcmp(tok[2], "3") == 0)
        s.type = 3;
    else
        return in2d_fail(err, errlen, path, line, "segment %d: type '%s' is not supported "
                         "(2 = line, 3 = rational spline)", n, tok[2]);
    if (ntok < 3 + s.type)
        return in2d_fail(err, errlen, path, line, "segment %d: type %d needs %d points", n,
                         s.type, s.type);
    for (int k = 0; k < s.type; k++)
        if (parse_int(tok[3 + k], &s.p[k]) < 0 || s.p[k] < 1)
            return in2d_fail(err, errlen, path, line, "segment %d: '%s' is not a point number",
                             n, tok[3 + k]);
    for (int i = 3 + s.type; i < ntok; i++) {
        int r;
        if (i == 3 + s.type && tok[i][0] != '-') {
            if (parse_real(tok[i], &s.ref) < 0 || !(s.ref > 0))
                return in2d_fail(err, errlen, path, line, "segment %d: refinement factor '%s' "
                                 "is not a positive number", n, tok[i]);
        } else if ((r = flag_positive(tok[i], "-ref", &s.ref)) != 0 ||
                   (r = flag_positive(tok[i], "-maxh", &s.maxh)) != 0) {
            if (r < 0)
                return in2d_fail(err, errlen, path, line, "segment %d: '%s' needs a positive "
                                 "number", n, tok[i]);
        } else if (strncmp(tok[i], "-bc=", 4) == 0) {
            if (parse_int(tok[i] + 4, &s.bc) < 0 || s.bc < 1 || s.bc > IN2D_MAX_ITEMS)
                return in2d_fail(err, errlen, path, line, "segment %d: '%s' needs a number in "
                                 "1..%d", n, tok[i], IN2D_MAX_ITEMS);
        } else if (strncmp(tok[i], "-bcname=", 8) == 0) {
            if (!is_name(tok[i] + 8))
                return in2d_fail(err, errlen, path, line, "segment %d: '%s' needs a name of "
                                 "letters, digits, '_', '.', '-' (at most %d)", n, tok[i],
                                 IN2D_MAX_NAME);
            snprintf(s.bcname, sizeof s.bcname, "%s", tok[i] + 8);
        } else if (strncmp(tok[i], "-copy=", 6) == 0) {
            return in2d_fail(err, errlen, path, line, "segment %d: periodic copies (-copy=) are "
                             "not supported by meshtune's netgen adapter", n);
        } else {
            return in2d_fail(err, errlen, path, line, "segment %d: unsupported option '%s' "
                             "(segments take -bc=, -bcname=, -maxh=, -ref=)", n, tok[i]);
        }
    }
    if (n > IN2D_MAX_ITEMS)
        return in2d_fail(err, errlen, path, line, "more than %d segments", IN2D_MAX_ITEMS);
    if (grow((void **)&g->segments, &g->cap_segments, g->nsegments, sizeof s) < 0)
        return in2d_fail(err, errlen, path, 0, "out of memory");
    g->segments[g->nsegments++] = s;
    if (s.left > g->ndomains)
        g->ndomains = s.left;
    if (s.right > g->ndomains)
        g->ndomains = s.right;
    return 0;
}

static int parse_material(struct in2d *g, char **tok, int ntok, const char *path, int line,
                          char *err, size_t errlen)
{
    int d;
    if (ntok < 2)
        return in2d_fail(err, errlen, path, line, "a material needs a domain number and a name");
    if (parse_int(tok[0], &d) < 0 || d < 1 || d > g->ndomains)
        return in2d_fail(err, errlen, path, line, "material domain '%s' is not one of the "
                         "segments' domains 1..%d", tok[0], g->ndomains);
    struct in2d_material *m = &g->materials[d];
    if (m->name[0])
        return in2d_fail(err, errlen, path, line, "domain %d has two materials", d);
    if (!is_name(tok[1]))
        return in2d_fail(err, errlen, path, line, "material name '%s' must be letters, digits, "
                         "'_', '.', '-' (at most %d), starting with a letter", tok[1],
                         IN2D_MAX_NAME);
    snprintf(m->name, sizeof m->name, "%s", tok[1]);
    for (int i = 2; i < ntok; i++) {
        int r = flag_positive(tok[i], "-maxh", &m->maxh);
        if (r < 0)
            return in2d_fail(err, errlen, path, line, "domain %d: '%s' needs a positive number",
                             d, tok[i]);
        if (r > 0)
            continue;
        if (strcmp(tok[i], "-quad") == 0)
            m->quad = 1;
        else
            return in2d_fail(err, errlen, path, line, "domain %d: unsupported option '%s' "
                             "(materials take -maxh= and -quad)", d, tok[i]);
    }
    return 0;
}

/* The smallest -maxh= allowed, as a share of the geometry's extent (its bounding box's
 * diagonal): a square of side D meshed at D / 1e4 is already 1e8 elements, the most a job's
 * size may ask for (proto/PROTOCOL.md, job.submit's metric.size), and a smaller one only
 * makes every evaluation run into its timeout or memory limit. */
#define IN2D_MIN_MAXH 1e-4

static int maxh_too_small(double maxh, double diag)
{
    return maxh > 0 && maxh < IN2D_MIN_MAXH * diag;
}

/* Every -maxh= of points, segments and materials against the geometry's extent. */
static int in2d_check_sizes(const struct in2d *g, const char *path, char *err, size_t errlen)
{
    double x0 = g->points[1].x, x1 = x0, y0 = g->points[1].y, y1 = y0, diag;
    static const char why[] = "is below %g times the geometry's extent (%g, its bounding "
                              "box's diagonal): more than 1e8 elements";
    char what[48] = "";
    double bad = 0;
    for (int p = 2; p <= g->npoints; p++) {
        const struct in2d_point *q = &g->points[p];
        x0 = q->x < x0 ? q->x : x0, x1 = q->x > x1 ? q->x : x1;
        y0 = q->y < y0 ? q->y : y0, y1 = q->y > y1 ? q->y : y1;
    }
    diag = hypot(x1 - x0, y1 - y0);
    for (int p = 1; p <= g->npoints && !bad; p++)
        if (maxh_too_small(g->points[p].maxh, diag))
            snprintf(what, sizeof what, "point %d", p), bad = g->points[p].maxh;
    for (int i = 0; i < g->nsegments && !bad; i++)
        if (maxh_too_small(g->segments[i].maxh, diag))
            snprintf(what, sizeof what, "segment %d", i + 1), bad = g->segments[i].maxh;
    for (int d = 1; g->has_materials && d <= g->ndomains && !bad; d++)
        if (maxh_too_small(g->materials[d].maxh, diag))
            snprintf(what, sizeof what, "domain %d", d), bad = g->materials[d].maxh;
    if (!bad)
        return 0;
    char msg[200];
    snprintf(msg, sizeof msg, why, IN2D_MIN_MAXH, diag);
    return in2d_fail(err, errlen, path, 0, "%s: -maxh=%g %s", what, bad, msg);
}

/* The boundary of each domain, walked with the domain on its left, must be closed (every point
 * is entered as often as it is left) and enclose a positive area (counter-clockwise outer
 * boundaries, clockwise holes). The area uses each spline's control polygon, which has the same
 * sign as the curved boundary's for any reasonable geometry. Wrongly oriented inner loops that
 * still leave a positive total are not caught here; the pool's timeout bounds those. */
static int in2d_check_boundaries(const struct in2d *g, const char *path, char *err,
                                 size_t errlen)
{
    int rc = 0;
    int *balance = calloc((size_t)g->npoints + 1, sizeof *balance);
    if (!balance)
        return in2d_fail(err, errlen, path, 0, "out of memory");
    for (int d = 1; d <= g->ndomains && rc == 0; d++) {
        double area2 = 0;
        int nseg = 0;
        memset(balance, 0, ((size_t)g->npoints + 1) * sizeof *balance);
        for (int i = 0; i < g->nsegments; i++) {
            const struct in2d_segment *s = &g->segments[i];
            if (s->left != d && s->right != d)
                continue;
            nseg++;
            int first = s->p[0], last = s->p[s->type - 1];
            int forward = s->left == d;
            balance[forward ? first : last]--; /* leaves */
            balance[forward ? last : first]++; /* enters */
            for (int k = 0; k + 1 < s->type; k++) {
                const struct in2d_point *a = &g->points[s->p[k]], *b = &g->points[s->p[k + 1]];
                double cross = a->x * b->y - b->x * a->y;
                area2 += forward ? cross : -cross;
            }
        }
        if (nseg == 0) {
            rc = in2d_fail(err, errlen, path, 0, "domain %d (of 1..%d) has no boundary segment",
                           d, g->ndomains);
            break;
        }
        for (int p = 1; p <= g->npoints; p++)
            if (balance[p] != 0) {
                rc = in2d_fail(err, errlen, path, 0, "the boundary of domain %d is not closed "
                               "at point %d", d, p);
                break;
            }
        if (rc == 0 && !(area2 > 0))
            rc = in2d_fail(err, errlen, path, 0, "the boundary of domain %d runs clockwise: "
                           "the domain must be on the left of its outer boundary (swap the "
                           "domain numbers or reverse the points)", d);
    }
    free(balance);
    return rc;
}

static int in2d_parse(const char *path, struct in2d *g, char *err, size_t errlen)
{
    enum { HEADER, GRADING, BODY } state = HEADER;
    enum { NONE, POINTS, SEGMENTS, MATERIALS };
    int section = NONE;
    int seen[4] = {0};
    int rc = 0, lineno = 0;
    char line[4096];
    memset(g, 0, sizeof *g);

    FILE *f = fopen(path, "re");
    if (!f)
        return in2d_fail(err, errlen, path, 0, "cannot open: %s", strerror(errno));
    size_t total = 0;
    while (fgets(line, sizeof line, f)) {
        lineno++;
        size_t len = strlen(line);
        total += len;
        if (total > IN2D_MAX_BYTES) {
            rc = in2d_fail(err, errlen, path, lineno, "file is larger than %u bytes",
                           IN2D_MAX_BYTES);
            goto out;
        }
        if (len == sizeof line - 1 && line[len - 1] != '\n' && !feof(f)) {
            rc = in2d_fail(err, errlen, path, lineno, "line longer than %zu characters",
                           sizeof line - 2);
            goto out;
        }
        for (size_t i = 0; i < len; i++)
            if ((unsigned char)line[i] < 0x20 && !isspace((unsigned char)line[i])) {
                rc = in2d_fail(err, errlen, path, lineno, "binary data (not an .in2d text "
                               "file)");
                goto out;
            }
        char *tok[MAX_TOKENS];
        int ntok = tokenize(line, tok);
        if (ntok < 0) {
            rc = in2d_fail(err, errlen, path, lineno, "more than %d items on one line",
                           MAX_TOKENS);
            goto out;
        }
        if (ntok == 0)
            continue;
        if (state == HEADER) {
            if (strcmp(tok[0], "splinecurves2dv2") != 0 || ntok != 1) {
                rc = in2d_fail(err, errlen, path, lineno, "not a netgen 2D geometry: expected "
                               "'splinecurves2dv2' as the first line, found '%s'", tok[0]);
                goto out;
            }
            state = GRADING;
        } else if (state == GRADING) {
            if (ntok != 1 || parse_real(tok[0], &g->elto0) < 0 || !(g->elto0 > 0) ||
                g->elto0 > 1e6) {
                rc = in2d_fail(err, errlen, path, lineno, "expected the grading factor (a "
                               "positive number) after the header, found '%s'", tok[0]);
                goto out;
            }
            state = BODY;
        } else if (isalpha((unsigned char)tok[0][0])) {
            int next = strcmp(tok[0], "points") == 0     ? POINTS
                       : strcmp(tok[0], "segments") == 0 ? SEGMENTS
                       : strcmp(tok[0], "materials") == 0 ? MATERIALS
                                                          : NONE;
            if (next == NONE || ntok != 1) {
                rc = in2d_fail(err, errlen, path, lineno, "unknown section '%s' (expected "
                               "points, segments or materials)", tok[0]);
                goto out;
            }
            if (seen[next]) {
                rc = in2d_fail(err, errlen, path, lineno, "second '%s' section", tok[0]);
                goto out;
            }
            /* netgen numbers domains while reading segments and needs them for materials. */
            if (next != section + 1) {
                rc = in2d_fail(err, errlen, path, lineno, "section '%s' out of order (points, "
                               "segments, then materials)", tok[0]);
                goto out;
            }
            if (next == MATERIALS) {
                g->materials = calloc((size_t)g->ndomains + 1, sizeof *g->materials);
                if (!g->materials) {
                    rc = in2d_fail(err, errlen, path, 0, "out of memory");
                    goto out;
                }
                g->has_materials = 1;
            }
            seen[next] = 1;
            section = next;
        } else if (section == POINTS) {
            if ((rc = parse_point(g, tok, ntok, path, lineno, err, errlen)) < 0)
                goto out;
        } else if (section == SEGMENTS) {
            if ((rc = parse_segment(g, tok, ntok, path, lineno, err, errlen)) < 0)
                goto out;
            const struct in2d_segment *s = &g->segments[g->nsegments - 1];
            for (int k = 0; k < s->type; k++)
                if (s->p[k] > g->npoints || !g->points[s->p[k]].defined) {
                    rc = in2d_fail(err, errlen, path, lineno, "segment %d references point %d, "
                                   "which is not defined", g->nsegments, s->p[k]);
                    goto out;
                }
            const struct in2d_point *a = &g->points[s->p[0]], *b = &g->points[s->p[s->type - 1]];
            if (a->x == b->x && a->y == b->y) {
                rc = in2d_fail(err, errlen, path, lineno, "segment %d starts and ends at the "
                               "same place", g->nsegments);
                goto out;
            }
        } else if (section == MATERIALS) {
            if ((rc = parse_material(g, tok, ntok, path, lineno, err, errlen)) < 0)
                goto out;
        } else {
            rc = in2d_fail(err, errlen, path, lineno, "data '%s' before the points section",
                           tok[0]);
            goto out;
        }
    }
    if (ferror(f)) {
        rc = in2d_fail(err, errlen, path, 0, "read error: %s", strerror(errno));
        goto out;
    }
    if (state != BODY) {
        rc = in2d_fail(err, errlen, path, 0, state == HEADER ? "empty file (not a netgen 2D "
                       "geometry)" : "ends after the header");
        goto out;
    }
    if (g->npoints == 0 || g->nsegments == 0) {
        rc = in2d_fail(err, errlen, path, 0, "no %s", g->npoints ? "segments" : "points");
        goto out;
    }
    for (int p = 1; p <= g->npoints; p++)
        if (!g->points[p].defined) {
            rc = in2d_fail(err, errlen, path, 0, "points are numbered up to %d but point %d is "
                           "missing", g->npoints, p);
            goto out;
        }
    rc = in2d_check_boundaries(g, path, err, errlen);
    if (rc == 0)
        rc = in2d_check_sizes(g, path, err, errlen);
out:
    fclose(f);
    if (rc < 0)
        in2d_free(g);
    return rc;
}

/* Writes the checked geometry in the form netgen's reader handles safely: every domain listed
 * under materials when the file had materials (netgen reads one line per domain), and a closing
 * `end` line, an unknown keyword that ends netgen's section loop before it reaches end of file. */
static int in2d_write(const struct in2d *g, FILE *f)
{
    fprintf(f, "splinecurves2dv2\n%.17g\npoints\n", g->elto0);
    for (int p = 1; p <= g->npoints; p++) {
        const struct in2d_point *q = &g->points[p];
        fprintf(f, "%d %.17g %.17g", p, q->x, q->y);
        if (q->ref > 0)
            fprintf(f, " -ref=%.17g", q->ref);
        if (q->maxh > 0)
            fprintf(f, " -maxh=%.17g", q->maxh);
        fputc('\n', f);
    }
    fputs("segments\n", f);
    for (int i = 0; i < g->nsegments; i++) {
        const struct in2d_segment *s = &g->segments[i];
        fprintf(f, "%d %d %d", s->left, s->right, s->type);
        for (int k = 0; k < s->type; k++)
            fprintf(f, " %d", s->p[k]);
        if (s->ref > 0)
            fprintf(f, " -ref=%.17g", s->ref);
        if (s->maxh > 0)
            fprintf(f, " -maxh=%.17g", s->maxh);
        if (s->bc > 0)
            fprintf(f, " -bc=%d", s->bc);
        if (s->bcname[0])
            fprintf(f, " -bcname=%s", s->bcname);
        fputc('\n', f);
    }
    if (g->has_materials) {
        fputs("materials\n", f);
        for (int d = 1; d <= g->ndomains; d++) {
            const struct in2d_material *m = &g->materials[d];
            if (m->name[0])
                fprintf(f, "%d %s", d, m->name);
            else
                fprintf(f, "%d domain%d", d, d);
            if (m->maxh > 0)
                fprintf(f, " -maxh=%.17g", m->maxh);
            if (m->quad)
                fputs(" -quad", f);
            fputc('\n', f);
        }
    }
    fputs("end\n", f);
    return ferror(f) ? MESH_EIO : 0;
}

int in2d_check(const char *path, FILE *out, char *err, size_t errlen)
{
    struct in2d g;
    int rc = in2d_parse(path, &g, err, errlen);
    if (rc < 0)
        return rc;
    rc = in2d_write(&g, out);
    if (rc < 0)
        snprintf(err, errlen, "%s: cannot write its checked copy", path);
    in2d_free(&g);
    return rc;
}
