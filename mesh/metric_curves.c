/* metric_curves.c: spans of mesh edges on curved geometry curves (metric_curves.h has the
 * definitions). Only line elements are looked at, so the cost is that of the boundary. */
#include "metric_curves.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define RAD2DEG (180.0 / 3.14159265358979323846)

struct curve_edge {
    int32_t curve;
    uint32_t lo, hi; /* end nodes, lo < hi */
    double span;     /* exact span or NAN */
};

static int cmp_edge(const void *pa, const void *pb)
{
    const struct curve_edge *a = pa, *b = pb;
    if (a->curve != b->curve)
        return a->curve < b->curve ? -1 : 1;
    if (a->lo != b->lo)
        return a->lo < b->lo ? -1 : 1;
    return (a->hi > b->hi) - (a->hi < b->hi);
}

/* SPAN_SLACK: node coordinates are rounded (a circle of 16 edges read from a file spans
 * 22.5000001 degrees per edge, the Gmsh adapter 22.500001), so a span at most this far above a
 * bin's bound stays in it. */
#define SPAN_SLACK 1e-4

int metric_span_bin(double span_deg)
{
    double k = ceil(2.0 * (span_deg - SPAN_SLACK)) - 1.0;
    if (!(k > 0)) /* also NAN */
        return 0;
    return k >= METRIC_SPAN_BINS - 1 ? METRIC_SPAN_BINS - 1 : (int)k;
}

int metric_span_limit_ok(double deg)
{
    return isfinite(deg) && deg >= 0.5 && deg <= 179.5 && floor(2.0 * deg) == 2.0 * deg;
}

size_t metric_curves_over(const struct metric_curve_stats *cs, double limit_deg)
{
    /* limit 0.5 j: the spans in bins j.. are above it */
    int j = (int)(2.0 * limit_deg), k;
    size_t n = 0;

    if (j < 0)
        j = 0;
    for (k = j; k < METRIC_SPAN_BINS; k++)
        n += cs->hist[k];
    return n;
}

/* Turn of the chain at v between its neighbours u and w: the angle between v - u and w - v. */
static double chain_turn(const struct mesh *m, uint32_t u, uint32_t v, uint32_t w)
{
    const double *pu = mesh_node_xyz(m, u), *pv = mesh_node_xyz(m, v), *pw = mesh_node_xyz(m, w);
    double a[3] = {pv[0] - pu[0], pv[1] - pu[1], pv[2] - pu[2]};
    double b[3] = {pw[0] - pv[0], pw[1] - pv[1], pw[2] - pv[2]};
    double c[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                   a[0] * b[1] - a[1] * b[0]};
    return atan2(sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]),
                 a[0] * b[0] + a[1] * b[1] + a[2] * b[2]) *
           RAD2DEG;
}

/* One curve's edges e[0..n): spans into span[], their sum returned. deg/nbr are per-node
 * scratch, all zero on entry and left zero on return. */
static double curve_spans(const struct mesh *m, const struct curve_edge *e, size_t n,
                          uint32_t *deg, uint32_t *nbr, double *span)
{
    double total = 0.0;
    size_t i;

    for (i = 0; i < n; i++) {
        uint32_t a = e[i].lo, b = e[i].hi;
        if (deg[a] < 2)
            nbr[2 * (size_t)a + deg[a]] = b;
        if (deg[b] < 2)
            nbr[2 * (size_t)b + deg[b]] = a;
        deg[a]++;
        deg[b]++;
    }
    for (i = 0; i < n; i++) {
        uint32_t end[2] = {e[i].lo, e[i].hi};
        double sum = 0.0;
        int k, inside = 0;
        if (isfinite(e[i].span)) {
            span[i] = e[i].span;
            total += span[i];
            continue;
        }
        for (k = 0; k < 2; k++) {
            uint32_t v = end[k];
            if (deg[v] != 2)
                continue; /* an end of the chain, or a branch: no turn of this curve */
            sum += chain_turn(m, nbr[2 * (size_t)v], v, nbr[2 * (size_t)v + 1]);
            inside++;
        }
        span[i] = inside ? sum / inside : 0.0;
        total += span[i];
    }
    for (i = 0; i < n; i++)
        deg[e[i].lo] = deg[e[i].hi] = 0;
    return total;
}

int metric_curves_measure(const struct mesh *m, struct metric_curve_stats *out)
{
    struct curve_edge *e = NULL;
    uint32_t *deg = NULL, *nbr = NULL;
    double *span = NULL;
    size_t n = 0, i, g, h;
    int rc = MESH_ENOMEM;

    memset(out, 0, sizeof(*out));
    for (i = 0; i < m->nothers; i++)
        n += m->others[i].dim == 1 && m->others[i].nnodes >= 2 && m->others[i].entity != 0;
    if (n == 0)
        return 0;
    e = malloc(n * sizeof(*e));
    span = malloc(n * sizeof(*span));
    deg = calloc(m->nnodes, sizeof(*deg));
    nbr = malloc(2 * m->nnodes * sizeof(*nbr));
    if (!e || !span || !deg || !nbr)
        goto out;
    n = 0;
    for (i = 0; i < m->nothers; i++) {
        const struct mesh_other *o = &m->others[i];
        uint32_t a, b;
        if (o->dim != 1 || o->nnodes < 2 || o->entity == 0)
            continue;
        a = m->other_nodes[o->first];
        b = m->other_nodes[o->first + 1];
        if (a == b) /* a collapsed line element joins nothing */
            continue;
        e[n++] = (struct curve_edge){o->entity, a < b ? a : b, a < b ? b : a, o->span};
    }
    qsort(e, n, sizeof(*e), cmp_edge);
    /* The same edge twice on one curve (a file listing it under two physical groups the way
     * MSH 2.2 does) is one edge; an exact span wins over none. */
    for (i = 0, h = 0; i < n; i++) {
        if (h && !cmp_edge(&e[h - 1], &e[i])) {
            if (!isfinite(e[h - 1].span))
                e[h - 1].span = e[i].span;
            continue;
        }
        e[h++] = e[i];
    }
    n = h;
    for (g = 0; g < n; g = h) {
        double total;
        for (h = g; h < n && e[h].curve == e[g].curve; h++)
            ;
        total = curve_spans(m, e + g, h - g, deg, nbr, span + g);
        if (!(total > METRIC_CURVED_DEG))
            continue;
        out->curves++;
        for (i = g; i < h; i++) {
            out->edges++;
            out->exact += isfinite(e[i].span);
            if (span[i] > out->span_max)
                out->span_max = span[i];
            out->hist[metric_span_bin(span[i])]++;
        }
    }
    rc = 0;
out:
    free(e);
    free(span);
    free(deg);
    free(nbr);
    return rc;
}
