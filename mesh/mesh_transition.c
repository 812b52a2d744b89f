/* mesh_transition.c: the structured transition of mesh_transition.h. */
#include "mesh_transition.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "mesh.h"

#define SMOOTH_SWEEPS 20 /* Laplacian sweeps over the interior nodes */

int mesh_transition_fits(long m, long nf, long nm)
{
    return m >= 1 && nf >= 1 && nm > nf && (nm - nf) % 2 == 0 && (nm - nf) / 2 <= nf;
}

size_t mesh_transition_id(const struct mesh_transition *t, enum mesh_transition_run run, long i)
{
    long m = t->m;
    switch (run) {
    case MT_BOTTOM:
        return (size_t)i;
    case MT_TOP:
        return (size_t)(m + 1 + i);
    case MT_FEW:
        return i == 0 ? 0 : i == t->nf ? (size_t)(m + 1) : (size_t)(2 * m + 1 + i);
    case MT_MANY:
        return i == 0 ? (size_t)m : i == t->nm ? (size_t)(2 * m + 1)
                                              : (size_t)(2 * m + t->nf + i);
    }
    return 0;
}

/* The points of one run at position x (0..edges) by linear interpolation. */
static void run_at(const double *pts, long edges, double x, double uv[2])
{
    long i = (long)floor(x);
    if (i < 0)
        i = 0;
    if (i >= edges)
        i = edges - 1;
    double f = x - (double)i;
    uv[0] = pts[2 * i] + f * (pts[2 * i + 2] - pts[2 * i]);
    uv[1] = pts[2 * i + 1] + f * (pts[2 * i + 3] - pts[2 * i + 1]);
}

struct runs {
    const double *bottom, *top, *few, *many;
    long m, nf, nm;
};

/* Transfinite interpolation of the four runs at (xi, eta). */
static void tfi(const struct runs *r, double xi, double eta, double uv[2])
{
    double b[2], t[2], f[2], n[2];
    const double *c00 = r->bottom, *c10 = r->bottom + 2 * r->m, *c01 = r->top;
    const double *c11 = r->top + 2 * r->m;
    run_at(r->bottom, r->m, xi * (double)r->m, b);
    run_at(r->top, r->m, xi * (double)r->m, t);
    run_at(r->few, r->nf, eta * (double)r->nf, f);
    run_at(r->many, r->nm, eta * (double)r->nm, n);
    for (int k = 0; k < 2; k++)
        uv[k] = (1 - xi) * f[k] + xi * n[k] + (1 - eta) * b[k] + eta * t[k] -
                ((1 - xi) * (1 - eta) * c00[k] + xi * (1 - eta) * c10[k] + xi * eta * c11[k] +
                 (1 - xi) * eta * c01[k]);
}

static size_t new_node(struct mesh_transition *t, const double uv[2])
{
    t->uv[2 * t->ninterior] = uv[0];
    t->uv[2 * t->ninterior + 1] = uv[1];
    return t->nboundary + t->ninterior++;
}

static void quad(struct mesh_transition *t, size_t a, size_t b, size_t c, size_t d)
{
    size_t *q = &t->quads[4 * t->nquads++];
    q[0] = a, q[1] = b, q[2] = c, q[3] = d;
}

/* Laplacian smoothing: each interior node to the mean of its edge neighbours (an inner edge
 * is seen from both its quadrangles, so every neighbour weighs alike), the boundary fixed. */
static int smooth(struct mesh_transition *t, const struct runs *r)
{
    size_t n = t->nboundary + t->ninterior;
    double *uv = malloc(2 * n * sizeof *uv), *sum = malloc(3 * n * sizeof *sum);
    if (!uv || !sum) {
        free(uv);
        free(sum);
        return MESH_ENOMEM;
    }
    const double *run[4] = {r->bottom, r->top, r->few, r->many};
    long len[4] = {r->m, r->m, r->nf, r->nm};
    for (int k = 0; k < 4; k++)
        for (long i = 0; i <= len[k]; i++)
            memcpy(&uv[2 * mesh_transition_id(t, (enum mesh_transition_run)k, i)],
                   &run[k][2 * i], 2 * sizeof *uv);
    memcpy(uv + 2 * t->nboundary, t->uv, 2 * t->ninterior * sizeof *uv);
    for (int it = 0; it < SMOOTH_SWEEPS; it++) {
        memset(sum, 0, 3 * n * sizeof *sum);
        for (size_t q = 0; q < t->nquads; q++)
            for (int v = 0; v < 4; v++) {
                size_t a = t->quads[4 * q + v], b = t->quads[4 * q + (v + 1) % 4];
                sum[3 * a] += uv[2 * b], sum[3 * a + 1] += uv[2 * b + 1], sum[3 * a + 2] += 1;
                sum[3 * b] += uv[2 * a], sum[3 * b + 1] += uv[2 * a + 1], sum[3 * b + 2] += 1;
            }
        for (size_t i = t->nboundary; i < n; i++)
            if (sum[3 * i + 2] > 0) {
                uv[2 * i] = sum[3 * i] / sum[3 * i + 2];
                uv[2 * i + 1] = sum[3 * i + 1] / sum[3 * i + 2];
            }
    }
    memcpy(t->uv, uv + 2 * t->nboundary, 2 * t->ninterior * sizeof *uv);
    free(uv);
    free(sum);
    return 0;
}

int mesh_transition_build(struct mesh_transition *t, const double *bottom, const double *top,
                          const double *few, const double *many, long m, long nf, long nm)
{
    memset(t, 0, sizeof *t);
    if (!mesh_transition_fits(m, nf, nm))
        return MESH_EINVAL;
    struct runs r = {bottom, top, few, many, m, nf, nm};
    long k = (nm - nf) / 2;
    t->m = m, t->nf = nf, t->nm = nm;
    t->nboundary = (size_t)(2 * m + nf + nm);
    size_t cap = (size_t)(m + 1) * (size_t)(nm + 1) + 2 * (size_t)k;
    double *a = malloc((size_t)(nm + 1) * sizeof *a);
    long *of = malloc((size_t)(nf + 1) * sizeof *of); /* base row r's index among the nm */
    char *tmpl = calloc((size_t)nf + 1, 1);
    size_t *node = malloc((size_t)(m + 1) * (size_t)(nm + 1) * sizeof *node);
    int rc = MESH_ENOMEM;
    t->uv = malloc(2 * cap * sizeof *t->uv);
    t->quads = malloc(4 * ((size_t)m * (size_t)nm + 4 * (size_t)k) * sizeof *t->quads);
    if (!a || !of || !tmpl || !node || !t->uv || !t->quads)
        goto out;
    for (long j = 0; j < k; j++)
        tmpl[(2 * j + 1) * nf / (2 * k)] = 1; /* the middles of k equal runs of rows */
    for (long row = 0, q = 0; row <= nf; row++) {
        of[row] = q;
        a[q++] = (double)row;
        if (row < nf && tmpl[row]) {
            a[q++] = row + 1.0 / 3;
            a[q++] = row + 2.0 / 3;
        }
    }
#define NODE(c, q) node[(size_t)(c) * (size_t)(nm + 1) + (size_t)(q)]
    /* column line 0 is the few side; lines 1..m carry all nm + 1 rows */
    for (long row = 0; row <= nf; row++)
        NODE(0, of[row]) = mesh_transition_id(t, MT_FEW, row);
    for (long c = 1; c <= m; c++) {
        double xi = (double)c / (double)m;
        for (long q = 0; q <= nm; q++) {
            if (c == m)
                NODE(c, q) = mesh_transition_id(t, MT_MANY, q);
            else if (q == 0)
                NODE(c, q) = mesh_transition_id(t, MT_BOTTOM, c);
            else if (q == nm)
                NODE(c, q) = mesh_transition_id(t, MT_TOP, c);
            else {
                double uv[2];
                tfi(&r, xi, (1 - xi) * a[q] / (double)nf + xi * (double)q / (double)nm, uv);
                NODE(c, q) = new_node(t, uv);
            }
        }
    }
    /* the template column */
    double xm = 0.5 / (double)m;
    for (long row = 0; row < nf; row++) {
        long q = of[row];
        size_t A = NODE(0, q), B = NODE(0, of[row + 1]);
        if (!tmpl[row]) {
            quad(t, A, NODE(1, q), NODE(1, q + 1), B);
            continue;
        }
        size_t D = NODE(1, q), P = NODE(1, q + 1), Q = NODE(1, q + 2), C = NODE(1, q + 3);
        double uv[2];
        tfi(&r, xm, (1 - xm) * a[q + 1] / (double)nf + xm * (double)(q + 1) / (double)nm, uv);
        size_t E = new_node(t, uv);
        tfi(&r, xm, (1 - xm) * a[q + 2] / (double)nf + xm * (double)(q + 2) / (double)nm, uv);
        size_t F = new_node(t, uv);
        quad(t, A, E, F, B);
        quad(t, A, D, P, E);
        quad(t, E, P, Q, F);
        quad(t, F, Q, C, B);
    }
    for (long c = 1; c < m; c++)
        for (long q = 0; q < nm; q++)
            quad(t, NODE(c, q), NODE(c + 1, q), NODE(c + 1, q + 1), NODE(c, q + 1));
#undef NODE
    rc = smooth(t, &r);
out:
    free(a);
    free(of);
    free(tmpl);
    free(node);
    return rc;
}

void mesh_transition_free(struct mesh_transition *t)
{
    free(t->uv);
    free(t->quads);
    memset(t, 0, sizeof *t);
}
