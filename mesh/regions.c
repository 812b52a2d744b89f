/* regions.c: regional metrics over physical groups (see regions.h for the definitions).
 * Works on corner nodes only: a walk "through the opposite edge" is a corner-edge notion, so
 * second-order elements are walked by their corners. No I/O, no weights.
 */
#include "regions.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Elements around each node (corner incidences, CSR): what the walks step through. */
struct topo {
    uint32_t *first; /* nnodes + 1 */
    uint32_t *elem;
};

static int topo_build(const struct mesh *m, struct topo *t)
{
    size_t i, k;

    t->first = calloc(m->nnodes + 1, sizeof *t->first);
    t->elem = NULL;
    if (!t->first)
        return MESH_ENOMEM;
    for (i = 0; i < m->nelems; i++)
        for (k = 0; k < m->elems[i].shape; k++)
            t->first[m->elems[i].node[k] + 1]++;
    for (i = 0; i < m->nnodes; i++)
        t->first[i + 1] += t->first[i];
    t->elem = malloc((t->first[m->nnodes] + 1) * sizeof *t->elem);
    uint32_t *fill = malloc((m->nnodes + 1) * sizeof *fill);
    if (!t->elem || !fill) {
        free(fill);
        return MESH_ENOMEM;
    }
    memcpy(fill, t->first, m->nnodes * sizeof *fill);
    for (i = 0; i < m->nelems; i++)
        for (k = 0; k < m->elems[i].shape; k++)
            t->elem[fill[m->elems[i].node[k]]++] = (uint32_t)i;
    free(fill);
    return 0;
}

static void topo_free(struct topo *t)
{
    free(t->first);
    free(t->elem);
}

/* Local index of corner edge (a, b) in element e (either direction), or -1. */
static int edge_index(const struct mesh_elem *e, uint32_t a, uint32_t b)
{
    for (int k = 0; k < e->shape; k++) {
        uint32_t p = e->node[k], q = e->node[(k + 1) % e->shape];
        if ((p == a && q == b) || (p == b && q == a))
            return k;
    }
    return -1;
}

/* Up to two elements having corner edge (a, b) (more on a non-manifold mesh: the first two).
 * Returns how many were found. */
static int edge_elems(const struct mesh *m, const struct topo *t, uint32_t a, uint32_t b,
                      int64_t out[2])
{
    int n = 0;
    out[0] = out[1] = -1;
    for (uint32_t i = t->first[a]; i < t->first[a + 1] && n < 2; i++)
        if (edge_index(&m->elems[t->elem[i]], a, b) >= 0)
            out[n++] = t->elem[i];
    return n;
}

static uint64_t edge_key(uint32_t a, uint32_t b)
{
    return a < b ? (uint64_t)a << 32 | b : (uint64_t)b << 32 | a;
}

static int cmp_u64(const void *x, const void *y)
{
    uint64_t a = *(const uint64_t *)x, b = *(const uint64_t *)y;
    return a < b ? -1 : a > b;
}

/* The physical group of dimension `dim` named `name`: its tag, or -1. */
static int physical_tag(const struct mesh *m, int dim, const char *name)
{
    for (size_t i = 0; i < m->nphysicals; i++)
        if (m->physicals[i].dim == dim && !strcmp(m->physicals[i].name, name))
            return m->physicals[i].tag;
    return -1;
}

static int entity_in(const struct mesh *m, int dim, int32_t entity, int ptag)
{
    const struct mesh_entity *e = mesh_find_entity(m, dim, entity);
    for (size_t i = 0; e && i < e->nphysicals; i++)
        if (e->physicals[i] == ptag)
            return 1;
    return 0;
}

/* The corner edges of the line elements of a named physical curve, sorted by key. */
struct curve {
    size_t n;
    uint64_t *key;
};

static int curve_load(const struct mesh *m, const char *name, const char *field,
                      struct curve *c, char *err, size_t errlen)
{
    int ptag = physical_tag(m, 1, name);
    size_t i;

    c->n = 0;
    c->key = NULL;
    if (ptag < 0) {
        snprintf(err, errlen, "%s: no physical curve named \"%s\" in the mesh", field, name);
        return MESH_EINVAL;
    }
    c->key = malloc((m->nothers + 1) * sizeof *c->key);
    if (!c->key)
        return MESH_ENOMEM;
    for (i = 0; i < m->nothers; i++) {
        const struct mesh_other *o = &m->others[i];
        if (o->dim != 1 || o->nnodes < 2 || !entity_in(m, 1, o->entity, ptag))
            continue;
        /* Line elements list their two end nodes first (Gmsh order). */
        c->key[c->n++] = edge_key(m->other_nodes[o->first], m->other_nodes[o->first + 1]);
    }
    if (!c->n) {
        snprintf(err, errlen, "%s: the physical curve \"%s\" has no line elements in the mesh",
                 field, name);
        free(c->key);
        c->key = NULL;
        return MESH_EINVAL;
    }
    qsort(c->key, c->n, sizeof *c->key, cmp_u64);
    return 0;
}

static int curve_has(const struct curve *c, uint64_t key)
{
    return bsearch(&key, c->key, c->n, sizeof *c->key, cmp_u64) != NULL;
}

/* Elements of a named physical surface: mask[e] = 1. "" selects every element. */
static int surface_mask(const struct mesh *m, const char *name, const char *field,
                        unsigned char *mask, char *err, size_t errlen)
{
    size_t i, n = 0;
    int ptag = name[0] ? physical_tag(m, 2, name) : 0;

    if (ptag < 0) {
        snprintf(err, errlen, "%s: no physical surface named \"%s\" in the mesh", field, name);
        return MESH_EINVAL;
    }
    for (i = 0; i < m->nelems; i++) {
        mask[i] = !name[0] || entity_in(m, 2, m->elems[i].entity, ptag);
        n += mask[i];
    }
    if (!n) {
        snprintf(err, errlen, "%s: the physical surface \"%s\" has no elements in the mesh",
                 field, name);
        return MESH_EINVAL;
    }
    return 0;
}

static double node_dist(const struct mesh *m, uint32_t a, uint32_t b)
{
    const double *p = mesh_node_xyz(m, a), *q = mesh_node_xyz(m, b);
    return sqrt((p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) +
                (p[2] - q[2]) * (p[2] - q[2]));
}

/* Area of the corner polygon (half the norm of the summed corner cross products). */
static double elem_area(const struct mesh *m, const struct mesh_elem *e)
{
    double s[3] = {0, 0, 0};
    const double *o = mesh_node_xyz(m, e->node[0]);
    for (int k = 1; k + 1 < e->shape; k++) {
        const double *p = mesh_node_xyz(m, e->node[k]), *q = mesh_node_xyz(m, e->node[k + 1]);
        double u[3] = {p[0] - o[0], p[1] - o[1], p[2] - o[2]};
        double v[3] = {q[0] - o[0], q[1] - o[1], q[2] - o[2]};
        s[0] += u[1] * v[2] - u[2] * v[1];
        s[1] += u[2] * v[0] - u[0] * v[2];
        s[2] += u[0] * v[1] - u[1] * v[0];
    }
    return 0.5 * sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2]);
}

/* One thickness walk from edge (a, b) into element e, towards curve `to`. Returns the layers
 * crossed on arrival, or -1 (triangle, a boundary that is not `to`, more than `k` layers). */
static int thickness_walk(const struct mesh *m, const struct topo *t, int64_t e, uint32_t a,
                          uint32_t b, const struct curve *to, int k)
{
    for (int layers = 1; layers <= k; layers++) {
        const struct mesh_elem *q = &m->elems[e];
        if (q->shape != MESH_QUAD)
            return -1;
        int l = edge_index(q, a, b);
        a = q->node[(l + 2) % 4];
        b = q->node[(l + 3) % 4];
        if (curve_has(to, edge_key(a, b)))
            return layers;
        int64_t nb[2];
        int n = edge_elems(m, t, a, b, nb);
        if (n < 2)
            return -1;
        e = nb[0] == e ? nb[1] : nb[0];
    }
    return -1;
}

/* Walks every edge of `from` towards `to`, adding to the thickness statistics. */
static void thickness_side(const struct mesh *m, const struct topo *t, const struct curve *from,
                           const struct curve *to, int k, struct region_stats *st)
{
    for (size_t i = 0; i < from->n; i++) {
        uint32_t a = (uint32_t)(from->key[i] >> 32), b = (uint32_t)from->key[i];
        int64_t nb[2];
        int n = edge_elems(m, t, a, b, nb), best = -1;
        for (int s = 0; s < n; s++) {
            int got = thickness_walk(m, t, nb[s], a, b, to, k);
            if (got > 0 && (best < 0 || got < best))
                best = got;
        }
        double len = node_dist(m, a, b);
        st->edges++;
        st->length += len;
        if (best != k) {
            st->mismatched++;
            st->mismatched_length += len;
        }
    }
}

/* Rows from every edge of `from`, inside `allowed`: marks the quads crossed in `in_row`.
 * `stamp` (one per element, zeroed) stops a row that comes back on itself. */
static void rows_walk(const struct mesh *m, const struct topo *t, const struct curve *from,
                      const unsigned char *allowed, unsigned char *in_row, uint32_t *stamp)
{
    for (size_t i = 0; i < from->n; i++) {
        uint32_t a = (uint32_t)(from->key[i] >> 32), b = (uint32_t)from->key[i];
        uint32_t id = (uint32_t)i + 1;
        int64_t nb[2];
        int n = edge_elems(m, t, a, b, nb);
        int64_t e = -1;
        for (int s = 0; s < n; s++)
            if (allowed[nb[s]])
                e = nb[s];
        while (e >= 0 && allowed[e] && m->elems[e].shape == MESH_QUAD && stamp[e] != id) {
            const struct mesh_elem *q = &m->elems[e];
            stamp[e] = id;
            in_row[e] = 1;
            int l = edge_index(q, a, b);
            a = q->node[(l + 2) % 4];
            b = q->node[(l + 3) % 4];
            if (edge_elems(m, t, a, b, nb) < 2)
                break;
            e = nb[0] == e ? nb[1] : nb[0];
        }
    }
}

/* Eq. (5) counts over the elements in `mask`. */
static void pattern_counts(const struct mesh *m, const struct topo *t, const unsigned char *mask,
                           struct region_stats *st)
{
    for (size_t v = 0; v < m->nnodes; v++) {
        size_t valence = 0;
        int boundary = 0;
        for (uint32_t i = t->first[v]; i < t->first[v + 1]; i++) {
            const struct mesh_elem *e = &m->elems[t->elem[i]];
            if (!mask[t->elem[i]])
                continue;
            valence++;
            /* The element's two edges at v: on the region's boundary if no other element of
             * the region shares them. */
            for (int k = 0; k < e->shape && !boundary; k++) {
                if (e->node[k] != v)
                    continue;
                uint32_t nbr[2] = {e->node[(k + 1) % e->shape],
                                   e->node[(k + e->shape - 1) % e->shape]};
                for (int s = 0; s < 2 && !boundary; s++) {
                    size_t shared = 0;
                    for (uint32_t j = t->first[v]; j < t->first[v + 1]; j++)
                        shared += mask[t->elem[j]] &&
                                  edge_index(&m->elems[t->elem[j]], (uint32_t)v, nbr[s]) >= 0;
                    boundary = shared == 1;
                }
            }
        }
        if (!valence)
            continue;
        st->nodes++;
        if (boundary)
            st->boundary2 += valence == 2;
        else
            st->interior4 += valence == 4;
    }
}

static int measure_one(const struct mesh *m, const struct topo *t, const struct region_def *d,
                       size_t idx, struct region_stats *st, unsigned char *mask,
                       unsigned char *mask2, uint32_t *stamp, char *err, size_t errlen)
{
    char field[64];
    struct curve c[REGION_LATERAL_MAX + 1];
    size_t nc = 0, i;
    int rc = 0;

    memset(st, 0, sizeof *st);
    st->kind = d->kind;
    memset(c, 0, sizeof c);
    switch (d->kind) {
    case REGION_THICKNESS:
        for (nc = 0; nc < 2; nc++) {
            snprintf(field, sizeof field, "regions[%zu].between[%zu]", idx, nc);
            if ((rc = curve_load(m, d->between[nc], field, &c[nc], err, errlen)) < 0)
                goto out;
        }
        thickness_side(m, t, &c[0], &c[1], d->layers, st);
        thickness_side(m, t, &c[1], &c[0], d->layers, st);
        break;
    case REGION_PATTERN:
        snprintf(field, sizeof field, "regions[%zu].region", idx);
        if ((rc = surface_mask(m, d->region, field, mask, err, errlen)) < 0)
            goto out;
        pattern_counts(m, t, mask, st);
        break;
    case REGION_FILLET_PATTERN:
        /* mask: the blade, then E2; mask2: E1, then E3. */
        snprintf(field, sizeof field, "regions[%zu].blade", idx);
        if ((rc = surface_mask(m, d->blade, field, mask, err, errlen)) < 0)
            goto out;
        snprintf(field, sizeof field, "regions[%zu].blade_start", idx);
        if ((rc = curve_load(m, d->blade_start, field, &c[nc++], err, errlen)) < 0)
            goto out;
        memset(mask2, 0, m->nelems);
        memset(stamp, 0, m->nelems * sizeof *stamp);
        rows_walk(m, t, &c[0], mask, mask2, stamp);
        for (i = 0; i < m->nelems; i++) {
            if (!mask[i])
                continue;
            double a = elem_area(m, &m->elems[i]);
            st->blade_elements++;
            st->blade_area += a;
            if (mask2[i]) {
                st->e1++;
                st->e1_area += a;
            }
        }
        snprintf(field, sizeof field, "regions[%zu].region", idx);
        if ((rc = surface_mask(m, d->region, field, mask, err, errlen)) < 0)
            goto out;
        for (i = 0; i < m->nelems; i++) {
            mask[i] = mask[i] && !mask2[i];
            st->e2 += mask[i];
        }
        memset(mask2, 0, m->nelems);
        for (size_t l = 0; l < d->nlateral; l++) {
            snprintf(field, sizeof field, "regions[%zu].lateral[%zu]", idx, l);
            if ((rc = curve_load(m, d->lateral[l], field, &c[nc++], err, errlen)) < 0)
                goto out;
            memset(stamp, 0, m->nelems * sizeof *stamp);
            rows_walk(m, t, &c[nc - 1], mask, mask2, stamp);
        }
        for (i = 0; i < m->nelems; i++)
            st->e3 += mask2[i];
        break;
    default:
        snprintf(err, errlen, "regions[%zu]: unknown kind", idx);
        rc = MESH_EINVAL;
    }
out:
    for (i = 0; i < nc && i <= REGION_LATERAL_MAX; i++)
        free(c[i].key);
    return rc;
}

int regions_measure(const struct mesh *m, const struct region_def *defs, size_t n,
                    struct region_stats *out, char *err, size_t errlen)
{
    struct topo t = {NULL, NULL};
    unsigned char *mask = NULL, *mask2 = NULL;
    uint32_t *stamp = NULL;
    int rc = 0;

    if (!n)
        return 0;
    if ((rc = topo_build(m, &t)) < 0)
        goto out;
    mask = malloc(m->nelems + 1);
    mask2 = malloc(m->nelems + 1);
    stamp = malloc((m->nelems + 1) * sizeof *stamp);
    if (!mask || !mask2 || !stamp) {
        rc = MESH_ENOMEM;
        goto out;
    }
    for (size_t i = 0; i < n && rc == 0; i++)
        rc = measure_one(m, &t, &defs[i], i, &out[i], mask, mask2, stamp, err, errlen);
out:
    if (rc == MESH_ENOMEM)
        snprintf(err, errlen, "out of memory measuring the regions");
    free(stamp);
    free(mask2);
    free(mask);
    topo_free(&t);
    return rc;
}

double region_value(const struct region_def *def, const struct region_stats *st)
{
    if (def->kind != st->kind)
        return NAN;
    switch (def->kind) {
    case REGION_THICKNESS:
        /* share of the bounding curves' length where the region is not k layers thick */
        return st->length > 0 ? st->mismatched_length / st->length : NAN;
    case REGION_PATTERN:
        /* paper eq. (5) over the region: 1 - (I + E) / N */
        return st->nodes ? 1.0 - (double)(st->interior4 + st->boundary2) / (double)st->nodes
                         : NAN;
    case REGION_FILLET_PATTERN: {
        if (!st->blade_elements)
            return NAN;
        /* paper eq. (4): (1 - E3 / E2) + P */
        double rows = st->e2 ? 1.0 - (double)st->e3 / (double)st->e2 : 0.0;
        double p = st->e1_area < REGION_FILLET_REACH * st->blade_area ? REGION_FILLET_PENALTY
                                                                       : 0.0;
        return rows + p;
    }
    }
    return NAN;
}

const char *region_kind_name(enum region_kind kind)
{
    switch (kind) {
    case REGION_THICKNESS:
        return "thickness";
    case REGION_PATTERN:
        return "pattern";
    case REGION_FILLET_PATTERN:
        return "fillet_pattern";
    }
    return NULL;
}
