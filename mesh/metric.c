/* metric.c: the paper's mesh quality metric (section 2), per element and per mesh.
 *
 * Element shape tests follow the ANSYS shape-testing definitions the paper used (aspect ratio by
 * the rectangle construction, maximum corner angle, maximum parallel deviation). The per-mesh
 * part reduces them to raw statistics; metric_score() weighs those. No I/O here.
 */
#include "metric.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define RAD2DEG (180.0 / 3.14159265358979323846)

/* ---- small vector helpers (3D: surface meshes may live anywhere in space) ---- */

static inline void vsub(double *r, const double *a, const double *b)
{
    r[0] = a[0] - b[0];
    r[1] = a[1] - b[1];
    r[2] = a[2] - b[2];
}

static inline void vmid(double *r, const double *a, const double *b)
{
    r[0] = 0.5 * (a[0] + b[0]);
    r[1] = 0.5 * (a[1] + b[1]);
    r[2] = 0.5 * (a[2] + b[2]);
}

static inline void vcross(double *r, const double *a, const double *b)
{
    r[0] = a[1] * b[2] - a[2] * b[1];
    r[1] = a[2] * b[0] - a[0] * b[2];
    r[2] = a[0] * b[1] - a[1] * b[0];
}

static inline double vdot(const double *a, const double *b)
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static inline double vlen(const double *a)
{
    return sqrt(vdot(a, a));
}

/* Unsigned angle between a and b in degrees; atan2 keeps precision near 0 and 180. */
static inline double vangle(const double *a, const double *b)
{
    double c[3];
    vcross(c, a, b);
    return atan2(vlen(c), vdot(a, b)) * RAD2DEG;
}

/* The ANSYS rectangle construction for one pair of lines: a rectangle whose length is `axis`
 * and whose width is the extent of `other` perpendicular to it. Returns long/short side. */
static double rectangle_ratio2(const double *axis, const double *other)
{
    /* The same ratio squared, without a square root: length^2 = |axis|^2 and width^2 =
     * |other x axis|^2 / |axis|^2. Callers take one sqrt of the worst. */
    double c[3], len2 = vdot(axis, axis), width2;

    if (len2 == 0.0)
        return INFINITY;
    vcross(c, other, axis);
    width2 = vdot(c, c) / len2;
    if (width2 == 0.0)
        return INFINITY;
    return len2 > width2 ? len2 / width2 : width2 / len2;
}

/* A relative tolerance for "zero area": below this share of the squared longest edge an element
 * has no usable shape (its aspect ratio is effectively infinite). */
#define DEGENERATE_AREA 1e-12

int metric_quad_shape(const double *p0, const double *p1, const double *p2, const double *p3,
                      const double *normal, struct metric_shape *s)
{
    const double *p[4] = {p0, p1, p2, p3};
    double e[4][3], m[4][3], l1[3], l2[3], d1[3], d2[3], n[3], t[4][3];
    double ar1, ar2, big = 0.0;
    int i, folded;

    for (i = 0; i < 4; i++) {
        vsub(e[i], p[(i + 1) % 4], p[i]);
        vmid(m[i], p[(i + 1) % 4], p[i]);
    }

    /* Aspect ratio: lines through midpoints of opposite edges, a rectangle on each. */
    vsub(l1, m[2], m[0]);
    vsub(l2, m[3], m[1]);
    ar1 = rectangle_ratio2(l1, l2);
    ar2 = rectangle_ratio2(l2, l1);
    s->aspect_ratio = sqrt(ar1 > ar2 ? ar1 : ar2);

    /* Area vector from the diagonals: exactly the shoelace area for a planar quad. */
    vsub(d1, p2, p0);
    vsub(d2, p3, p1);
    vcross(n, d1, d2);
    s->area_vector[0] = 0.5 * n[0];
    s->area_vector[1] = 0.5 * n[1];
    s->area_vector[2] = 0.5 * n[2];
    s->area = 0.5 * vlen(n);
    if (normal && vdot(normal, normal) > 0.0)
        memcpy(n, normal, sizeof(n));

    /* Corner angles measured inside the element, oriented by n: a corner turning the wrong way
     * round (reflex) reads above 180. */
    /* Corner angles measured inside the element, oriented by n: a corner turning the wrong way
     * round (reflex) reads above 180. Corners are ranked by a pseudo-angle (monotone in the
     * angle, no trigonometry) and only the largest is converted: atan2 was most of the cost. */
    {
        double len[4], key_best = -1.0, nl = normal ? vlen(n) : 2.0 * s->area;
        int best = 0;
        for (i = 0; i < 4; i++)
            len[i] = vlen(e[i]);
        big = len[0];
        for (i = 1; i < 4; i++)
            if (len[i] > big)
                big = len[i];
        s->longest_edge = big;
        for (i = 0; i < 4; i++) {
            const double *a = e[i], *bp = e[(i + 3) % 4]; /* to the next; from the previous */
            double c[3], cosn, key, ll = len[i] * len[(i + 3) % 4];
            double b[3] = {-bp[0], -bp[1], -bp[2]};         /* towards the previous corner */
            vcross(c, a, b);
            cosn = ll > 0 ? vdot(a, b) / ll : 1.0;
            key = vdot(c, n) >= 0.0 ? 1.0 - cosn : 3.0 + cosn;
            if (key > key_best) {
                key_best = key;
                best = i;
            }
        }
        {
            const double *a = e[best], *bp = e[(best + 3) % 4];
            double c[3], b[3] = {-bp[0], -bp[1], -bp[2]}, ang;
            vcross(c, a, b);
            ang = atan2(vdot(c, n) / (nl > 0 ? nl : 1.0), vdot(a, b)) * RAD2DEG;
            s->max_angle = ang < 0.0 ? ang + 360.0 : ang;
        }

        /* Parallel deviation: opposite edges oriented the same way (e2, e3 reversed); the
         * larger angle is the one with the smaller cosine. */
        {
            double c02 = len[0] * len[2] > 0 ? -vdot(e[0], e[2]) / (len[0] * len[2]) : 1.0;
            double c13 = len[1] * len[3] > 0 ? -vdot(e[1], e[3]) / (len[1] * len[3]) : 1.0;
            int k = c02 <= c13 ? 0 : 1;
            double r[3] = {-e[k + 2][0], -e[k + 2][1], -e[k + 2][2]};
            s->parallel_deviation = vangle(e[k], r);
        }
    }

    big = s->longest_edge * s->longest_edge;

    /* Folded over itself (a "bowtie"): neither diagonal splits it into two triangles turning
     * the same way. A non-convex (chevron) quad keeps one good diagonal and stays valid. */
    for (i = 0; i < 4; i++) {
        double a[3], b[3];
        vsub(a, p[(i + 1) % 4], p[i]);
        vsub(b, p[(i + 2) % 4], p[i]);
        vcross(t[i], a, b); /* triangle (i, i+1, i+2) */
    }
    folded = vdot(t[0], t[2]) < 0.0 && vdot(t[1], t[3]) < 0.0;
    /* A collapsed edge makes a quad a triangle in disguise: its Jacobian vanishes there. */
    for (i = 0; i < 4; i++)
        if (!(vdot(e[i], e[i]) > DEGENERATE_AREA * big))
            folded = 1;
    s->degenerate = folded || !(s->area > DEGENERATE_AREA * big) || !isfinite(s->aspect_ratio);
    return s->degenerate;
}

int metric_tri_shape(const double *p0, const double *p1, const double *p2,
                     struct metric_shape *s)
{
    const double *p[3] = {p0, p1, p2};
    double e[3][3], n[3], worst = 0.0;
    int i;

    for (i = 0; i < 3; i++)
        vsub(e[i], p[(i + 1) % 3], p[i]);
    vcross(n, e[0], e[2]);
    s->area = 0.5 * vlen(n);
    /* e0 x e2 turns the other way round from the node order: the area vector is its opposite */
    s->area_vector[0] = -0.5 * n[0];
    s->area_vector[1] = -0.5 * n[1];
    s->area_vector[2] = -0.5 * n[2];

    /* Aspect ratio: from each corner, the median and the midline parallel to the opposite
     * edge; a rectangle on each; the worst ratio over the corners, divided by sqrt(3) so the
     * equilateral triangle reads 1. */
    for (i = 0; i < 3; i++) {
        const double *c = p[i], *a = p[(i + 1) % 3], *b = p[(i + 2) % 3];
        double mab[3], mca[3], mcb[3], med[3], mid[3], r;
        vmid(mab, a, b);
        vmid(mca, c, a);
        vmid(mcb, c, b);
        vsub(med, mab, c);
        vsub(mid, mcb, mca);
        r = rectangle_ratio2(med, mid);
        if (r > worst)
            worst = r;
        r = rectangle_ratio2(mid, med);
        if (r > worst)
            worst = r;
    }
    s->aspect_ratio = sqrt(worst / 3.0);

    /* Rank corners by normalised cosine; one atan2 for the widest. */
    {
        double len[3], cbest = 2.0;
        int best = 0;
        for (i = 0; i < 3; i++)
            len[i] = vlen(e[i]);
        s->longest_edge = len[0] > len[1] ? (len[0] > len[2] ? len[0] : len[2])
                                          : (len[1] > len[2] ? len[1] : len[2]);
        for (i = 0; i < 3; i++) {
            /* corner i: edges e[i] (to the next) and -e[i-1] (to the previous) */
            const double *bp = e[(i + 2) % 3];
            double ll = len[i] * len[(i + 2) % 3];
            double cosn = ll > 0 ? -vdot(e[i], bp) / ll : 1.0;
            if (cosn < cbest) {
                cbest = cosn;
                best = i;
            }
        }
        {
            const double *bp = e[(best + 2) % 3];
            double b[3] = {-bp[0], -bp[1], -bp[2]};
            s->max_angle = vangle(e[best], b);
        }
    }
    s->parallel_deviation = NAN;
    s->degenerate = !(s->area > DEGENERATE_AREA * s->longest_edge * s->longest_edge) ||
                    !isfinite(s->aspect_ratio);
    return s->degenerate;
}

void metric_settings_default(struct metric_settings *s)
{
    memset(s, 0, sizeof(*s));
    s->size = 0.0;
    s->max_edge = 0.0;
    s->max_span_deg = 22.5;
    metric_weights_preset("default", &s->weights);
    s->typical = (struct metric_typical){
        .aspect_ratio_mean = 1.5, .aspect_ratio_dev = 0.25,
        .corner_angle_mean = 25, .corner_angle_dev = 10,
        .parallel_deviation_mean = 25, .parallel_deviation_dev = 10};
}

/* The default weights, and why (README, "The metric"; measured on data/fillet.geo,
 * tests/data/plate_hole.geo and tests/data/fir_slot.geo with the fast preset):
 * - pattern 3, quality 2, count 1, invalid 10: the paper's order of importance (pattern,
 *   then element quality, then element count) and its weights.
 * - triangle 3: one triangle costs as much as the whole pattern term can, so a mesh with a
 *   triangle loses to any all-quad mesh of similar shape (with 1, triangle meshes with their
 *   near-perfect shape scores won on the plate).
 * - oversize 10: a share, so with 1 the 2 % of elements over 1.5 S cost 0.02 and did not
 *   stop the coarsening that eq. (3) rewards; the paper needed its penalty for the same
 *   reason (section 5.2.2).
 * - resolution 3: every curved-boundary edge over the limit costs as much as the whole
 *   pattern term, enough to pay for the element count a resolved fillet or hole needs.
 * "paper" is the metric as it was before the feature resolution term. */
int metric_weights_preset(const char *name, struct metric_weights *w)
{
    static const struct {
        const char *name;
        struct metric_weights w;
    } presets[] = {
        {"default", {.pattern = 3, .quality = 2, .count = 1, .triangle = 3, .oversize = 10,
                     .invalid = 10, .resolution = 3}},
        {"paper", {.pattern = 3, .quality = 2, .count = 1, .triangle = 1, .oversize = 1,
                   .invalid = 10, .resolution = 0}},
    };
    for (size_t i = 0; i < sizeof presets / sizeof presets[0]; i++)
        if (name && !strcmp(name, presets[i].name)) {
            *w = presets[i].w;
            return 0;
        }
    return MESH_EINVAL;
}

/* ---- per-mesh measurement ---- */

/* Scratch buffers by role. They live in a metric_workspace so that a caller scoring many meshes
 * (a worker, the benchmark) reuses warm memory: at a million elements, first-touch page faults
 * on fresh allocations cost more than the geometry itself. */
enum ws_slot { WS_VAL, WS_INVERTED, WS_ENT_OF, WS_REF, WS_FIRST, WS_USE, WS_FILL, WS_VALENCE,
               WS_BOUNDARY, WS_NSLOTS };
_Static_assert(WS_NSLOTS == METRIC_WS_SLOTS, "metric.h sizes the workspace for every slot");

/* Returns a buffer of at least `bytes` for `slot` (zeroed if asked), or NULL. Borrowed: valid
 * until the workspace is freed or the slot is asked for again. */
static void *ws_get(struct metric_workspace *ws, enum ws_slot slot, size_t bytes, int zero)
{
    if (bytes == 0)
        bytes = 1;
    if (ws->cap[slot] < bytes) {
        void *p = realloc(ws->buf[slot], bytes);
        if (!p)
            return NULL;
        ws->buf[slot] = p;
        ws->cap[slot] = bytes;
    }
    if (zero)
        memset(ws->buf[slot], 0, bytes);
    return ws->buf[slot];
}

void metric_workspace_free(struct metric_workspace *ws)
{
    int i;
    for (i = 0; i < METRIC_WS_SLOTS; i++) {
        free(ws->buf[i]);
        ws->buf[i] = NULL;
        ws->cap[i] = 0;
    }
}

/* Edge incidence in compressed rows keyed by the lower node index: for node a, the entries
 * first[a]..first[a+1] hold every element edge (a, b) with a < b, packed as (b << 32 | element)
 * and sorted, so the uses of one edge are adjacent. Counting sort makes this linear in the
 * number of elements, which is what keeps scoring at millions of elements/s; sorting each row
 * (instead of comparing all pairs in it) keeps a fan of a million triangles around one node
 * from turning it quadratic. */
struct edge_rows {
    uint32_t *first; /* nnodes + 1 */
    uint64_t *use;
};

#define USE_OTHER(u) ((uint32_t)((u) >> 32))
#define USE_ELEM(u) ((uint32_t)((u)&0xffffffffu))

static int cmp_u64(const void *a, const void *b)
{
    uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return (x > y) - (x < y);
}

static void sort_row(uint64_t *u, size_t n)
{
    size_t i, j;

    if (n > 16) {
        qsort(u, n, sizeof(*u), cmp_u64);
        return;
    }
    for (i = 1; i < n; i++) {
        uint64_t v = u[i];
        for (j = i; j > 0 && u[j - 1] > v; j--)
            u[j] = u[j - 1];
        u[j] = v;
    }
}

static int edge_rows_build(const struct mesh *m, struct metric_workspace *ws, struct edge_rows *r)
{
    size_t i, nuse = 0;
    uint32_t *fill;

    memset(r, 0, sizeof(*r));
    for (i = 0; i < m->nelems; i++)
        nuse += m->elems[i].shape;
    if (nuse >= UINT32_MAX || m->nnodes >= UINT32_MAX)
        return MESH_ENOMEM;
    r->first = ws_get(ws, WS_FIRST, (m->nnodes + 1) * sizeof(uint32_t), 1);
    r->use = ws_get(ws, WS_USE, nuse * sizeof(uint64_t), 0);
    fill = ws_get(ws, WS_FILL, m->nnodes * sizeof(uint32_t), 0);
    if (!r->first || !r->use || !fill)
        return MESH_ENOMEM;
    for (i = 0; i < m->nelems; i++) {
        const struct mesh_elem *e = &m->elems[i];
        int k, n = e->shape;
        for (k = 0; k < n; k++) {
            uint32_t a = e->node[k], b = e->node[(k + 1) % n];
            r->first[(a < b ? a : b) + 1]++;
        }
    }
    for (i = 0; i < m->nnodes; i++)
        r->first[i + 1] += r->first[i];
    memcpy(fill, r->first, m->nnodes * sizeof(uint32_t));
    for (i = 0; i < m->nelems; i++) {
        const struct mesh_elem *e = &m->elems[i];
        int k, n = e->shape;
        for (k = 0; k < n; k++) {
            uint32_t a = e->node[k], b = e->node[(k + 1) % n];
            uint32_t lo = a < b ? a : b, hi = a < b ? b : a;
            r->use[fill[lo]++] = (uint64_t)hi << 32 | (uint64_t)i;
        }
    }
    for (i = 0; i < m->nnodes; i++)
        sort_row(r->use + r->first[i], r->first[i + 1] - r->first[i]);
    return 0;
}

/* Length of the run of uses of the same edge starting at `a` in row [.., end). */
static uint32_t edge_run(const struct edge_rows *r, uint32_t a, uint32_t end)
{
    uint32_t b = a + 1;
    while (b < end && USE_OTHER(r->use[b]) == USE_OTHER(r->use[a]))
        b++;
    return b - a;
}

/* Per surface entity: the sum of its elements' area vectors. When the elements of an entity
 * nearly all face one way (a planar cross-section, the common case) that sum is the reference
 * orientation and any element facing against it is inverted. On a curved surface the sum means
 * little, and each element is compared with its edge neighbours instead. */
struct entity_sum {
    int32_t tag;
    double sum[3];
    double abs_area;
    int planar;
};

#define PLANAR_COHERENCE 0.9

static int entity_index(struct entity_sum **es, size_t *n, size_t *cap, int32_t tag,
                        size_t *last)
{
    size_t i;

    if (*last < *n && (*es)[*last].tag == tag)
        return (int)*last;
    for (i = 0; i < *n; i++)
        if ((*es)[i].tag == tag) {
            *last = i;
            return (int)i;
        }
    if (*n == *cap) {
        size_t nc = *cap ? 2 * *cap : 8;
        struct entity_sum *ne = realloc(*es, nc * sizeof(**es));
        if (!ne)
            return MESH_ENOMEM;
        *es = ne;
        *cap = nc;
    }
    memset(&(*es)[*n], 0, sizeof(**es));
    (*es)[*n].tag = tag;
    *last = *n;
    return (int)(*n)++;
}

static void elem_area_vector(const struct mesh *m, const struct mesh_elem *e, double *n)
{
    const double *p0 = mesh_node_xyz(m, e->node[0]), *p1 = mesh_node_xyz(m, e->node[1]),
                 *p2 = mesh_node_xyz(m, e->node[2]);
    double a[3], b[3];

    if (e->shape == MESH_QUAD) {
        vsub(a, p2, p0);
        vsub(b, mesh_node_xyz(m, e->node[3]), p1);
    } else {
        vsub(a, p1, p0);
        vsub(b, p2, p0);
    }
    vcross(n, a, b);
    n[0] *= 0.5;
    n[1] *= 0.5;
    n[2] *= 0.5;
}

static void elem_shape(const struct mesh *m, const struct mesh_elem *e, struct metric_shape *s)
{
    if (e->shape == MESH_QUAD)
        metric_quad_shape(mesh_node_xyz(m, e->node[0]), mesh_node_xyz(m, e->node[1]),
                          mesh_node_xyz(m, e->node[2]), mesh_node_xyz(m, e->node[3]), NULL, s);
    else
        metric_tri_shape(mesh_node_xyz(m, e->node[0]), mesh_node_xyz(m, e->node[1]),
                         mesh_node_xyz(m, e->node[2]), s);
}

/* Everything metric_measure and metric_elem_shapes share: per-element shape values, inversion
 * flags and the edge rows (for the pattern counts). Arrays are indexed by element. Only three
 * doubles per element are kept (aspect ratio, angle excess, parallel deviation): at a million
 * elements, memory touched is what scoring time is made of. */
struct measure_work {
    double *val; /* 3 per element */
    unsigned char *inverted;
    struct edge_rows rows;
    double area, longest_edge;
    size_t oversize;
};

static int measure_work_build(const struct mesh *m, double max_edge, struct metric_workspace *ws,
                              struct measure_work *w)
{
    struct entity_sum *es = NULL;
    size_t nes = 0, capes = 0, last = 0, i;
    double *ref = NULL;
    int32_t *ent_of = NULL;
    int rc = MESH_ENOMEM, need_neighbours = 0;

    memset(w, 0, sizeof(*w));
    if (m->nelems == 0)
        return MESH_EINVAL;
    w->val = ws_get(ws, WS_VAL, m->nelems * 3 * sizeof(double), 0);
    w->inverted = ws_get(ws, WS_INVERTED, m->nelems, 0);
    ent_of = ws_get(ws, WS_ENT_OF, m->nelems * sizeof(int32_t), 0);
    if (!w->val || !w->inverted || !ent_of)
        goto out;

    for (i = 0; i < m->nelems; i++) {
        const struct mesh_elem *e = &m->elems[i];
        struct metric_shape sh;
        double n[3], *v = w->val + 3 * i;
        int k;
        elem_shape(m, e, &sh);
        v[0] = sh.aspect_ratio;
        v[1] = sh.max_angle - (e->shape == MESH_QUAD ? 90.0 : 60.0);
        v[2] = sh.parallel_deviation;
        w->inverted[i] = (unsigned char)sh.degenerate;
        w->area += sh.area;
        if (sh.longest_edge > w->longest_edge)
            w->longest_edge = sh.longest_edge;
        if (max_edge > 0 && sh.longest_edge > max_edge)
            w->oversize++;
        memcpy(n, sh.area_vector, sizeof(n));
        k = entity_index(&es, &nes, &capes, e->entity, &last);
        if (k < 0)
            goto out;
        ent_of[i] = k;
        es[k].sum[0] += n[0];
        es[k].sum[1] += n[1];
        es[k].sum[2] += n[2];
        es[k].abs_area += vlen(n);
    }
    for (i = 0; i < nes; i++) {
        es[i].planar = vlen(es[i].sum) > PLANAR_COHERENCE * es[i].abs_area;
        if (!es[i].planar)
            need_neighbours = 1;
    }

    if ((rc = edge_rows_build(m, ws, &w->rows)) < 0)
        goto out;
    rc = MESH_ENOMEM;

    if (need_neighbours) {
        /* Reference of an element on a curved entity: the summed area vectors of the
         * neighbours across its edges, in the same entity. */
        ref = ws_get(ws, WS_REF, m->nelems * 3 * sizeof(double), 1);
        if (!ref)
            goto out;
        for (i = 0; i < m->nnodes; i++) {
            uint32_t a, end = w->rows.first[i + 1], run;
            for (a = w->rows.first[i]; a < end; a += run) {
                uint32_t ea, eb;
                double na[3], nb[3];
                run = edge_run(&w->rows, a, end);
                if (run != 2) /* boundary or non-manifold edge: no single neighbour */
                    continue;
                ea = USE_ELEM(w->rows.use[a]);
                eb = USE_ELEM(w->rows.use[a + 1]);
                if (ent_of[ea] != ent_of[eb])
                    continue;
                elem_area_vector(m, &m->elems[ea], na);
                elem_area_vector(m, &m->elems[eb], nb);
                ref[3 * ea] += nb[0];
                ref[3 * ea + 1] += nb[1];
                ref[3 * ea + 2] += nb[2];
                ref[3 * eb] += na[0];
                ref[3 * eb + 1] += na[1];
                ref[3 * eb + 2] += na[2];
            }
        }
    }

    /* The area vector is recomputed rather than kept: one cross product is cheaper than
     * 24 bytes per element of memory traffic. */
    for (i = 0; i < m->nelems; i++) {
        const struct entity_sum *s = &es[ent_of[i]];
        const double *r = s->planar ? s->sum : ref + 3 * i;
        double n[3];
        if (w->inverted[i])
            continue;
        elem_area_vector(m, &m->elems[i], n);
        w->inverted[i] = vdot(n, r) < 0.0;
    }
    rc = 0;
out:
    free(es);
    return rc;
}

int metric_elem_shapes(const struct mesh *m, struct metric_shape *shapes,
                       unsigned char *inverted)
{
    struct metric_workspace ws = METRIC_WORKSPACE_INIT;
    struct measure_work w;
    size_t i;
    int rc = measure_work_build(m, 0, &ws, &w);

    if (rc == 0) {
        for (i = 0; i < m->nelems; i++)
            elem_shape(m, &m->elems[i], &shapes[i]);
        memcpy(inverted, w.inverted, m->nelems);
    }
    metric_workspace_free(&ws);
    return rc;
}

/* Paper eq. (1): mean absolute deviation from the mean, over the valid elements (and only the
 * quads for the parallel deviation). */
static void mean_dev(const struct measure_work *w, const struct mesh *m, int which,
                     double *mean, double *dev, size_t *count)
{
    double sum = 0.0, sd = 0.0;
    size_t i, c = 0;

    for (i = 0; i < m->nelems; i++) {
        if (w->inverted[i] || (which == 2 && m->elems[i].shape != MESH_QUAD))
            continue;
        sum += w->val[3 * i + which];
        c++;
    }
    *count = c;
    if (c == 0) {
        *mean = *dev = NAN;
        return;
    }
    *mean = sum / (double)c;
    for (i = 0; i < m->nelems; i++) {
        if (w->inverted[i] || (which == 2 && m->elems[i].shape != MESH_QUAD))
            continue;
        sd += fabs(w->val[3 * i + which] - *mean);
    }
    *dev = sd / (double)c;
}

int metric_measure(const struct mesh *m, double max_edge, struct metric_stats *st)
{
    struct metric_workspace ws = METRIC_WORKSPACE_INIT;
    int rc = metric_measure_ws(m, max_edge, &ws, st);
    metric_workspace_free(&ws);
    return rc;
}

int metric_measure_ws(const struct mesh *m, double max_edge, struct metric_workspace *ws,
                      struct metric_stats *st)
{
    struct measure_work w;
    uint32_t *valence = NULL;
    unsigned char *on_boundary = NULL;
    size_t i;
    int rc;

    memset(st, 0, sizeof(*st));
    if ((rc = measure_work_build(m, max_edge, ws, &w)) < 0)
        return rc;
    valence = ws_get(ws, WS_VALENCE, m->nnodes * sizeof(uint32_t), 1);
    on_boundary = ws_get(ws, WS_BOUNDARY, m->nnodes, 1);
    if (!valence || !on_boundary)
        return MESH_ENOMEM;

    st->elements = m->nelems;
    st->area = w.area;
    st->longest_edge = w.longest_edge;
    st->oversize = w.oversize;
    st->max_edge = max_edge > 0 ? max_edge : 0;
    for (i = 0; i < m->nelems; i++) {
        const struct mesh_elem *e = &m->elems[i];
        int k;
        if (e->shape == MESH_QUAD)
            st->quads++;
        else
            st->triangles++;
        st->inverted += w.inverted[i];
        for (k = 0; k < e->shape; k++)
            valence[e->node[k]]++;
    }

    /* An edge used by exactly one element is on the boundary, and so are its two nodes. Edges
     * used twice (also across two surfaces that share nodes) are interior. */
    for (i = 0; i < m->nnodes; i++) {
        uint32_t a, end = w.rows.first[i + 1], run;
        for (a = w.rows.first[i]; a < end; a += run) {
            run = edge_run(&w.rows, a, end);
            if (run == 1) {
                on_boundary[i] = 1;
                on_boundary[USE_OTHER(w.rows.use[a])] = 1;
            }
        }
    }
    for (i = 0; i < m->nnodes; i++) {
        if (!valence[i])
            continue;
        st->nodes++;
        if (on_boundary[i])
            st->boundary2 += valence[i] == 2;
        else
            st->interior4 += valence[i] == 4;
    }

    mean_dev(&w, m, 0, &st->aspect_ratio_mean, &st->aspect_ratio_dev, &st->shape_elements);
    mean_dev(&w, m, 1, &st->corner_angle_excess_mean, &st->corner_angle_excess_dev,
             &st->shape_elements);
    mean_dev(&w, m, 2, &st->parallel_deviation_mean, &st->parallel_deviation_dev,
             &st->shape_quads);
    st->version = METRIC_STATS_VERSION;
    return metric_curves_measure(m, &st->curves);
}

/* Paper eq. (2): (value - perfect) / (typical - perfect). A statistic that does not apply
 * (NAN) adds nothing. */
static double scaled(double value, double perfect, double typical)
{
    if (isnan(value))
        return 0.0;
    return (value - perfect) / (typical - perfect);
}

/* Adds w x value to the total (nothing for a term that does not apply) and lists the term. */
static void add_term(struct metric_score *out, const char *name, double w, double value,
                     int region)
{
    if (isnan(value))
        return;
    out->total += w * value;
    if (out->nterms < METRIC_TERMS_MAX)
        out->terms[out->nterms++] = (struct metric_term){name, value, w, region};
}

void metric_score(const struct metric_stats *st, const struct metric_settings *s,
                  struct metric_score *out)
{
    const struct metric_typical *t = &s->typical;
    double n = (double)st->elements;

    out->element_quality = scaled(st->aspect_ratio_mean, 1.0, t->aspect_ratio_mean) +
                           scaled(st->aspect_ratio_dev, 0.0, t->aspect_ratio_dev) +
                           scaled(st->corner_angle_excess_mean, 0.0, t->corner_angle_mean) +
                           scaled(st->corner_angle_excess_dev, 0.0, t->corner_angle_dev) +
                           scaled(st->parallel_deviation_mean, 0.0, t->parallel_deviation_mean) +
                           scaled(st->parallel_deviation_dev, 0.0, t->parallel_deviation_dev);
    /* paper eq. (5): 1 - (I + E) / N */
    out->pattern = st->nodes ? 1.0 - (double)(st->interior4 + st->boundary2) / (double)st->nodes
                             : NAN;
    /* paper eq. (3): N / (A / S^2) */
    out->element_count = s->size > 0 && st->area > 0 ? n / (st->area / (s->size * s->size)) : NAN;
    out->triangle = st->triangles ? 1.0 : 0.0;
    out->oversize = s->max_edge > 0 && n > 0 ? (double)st->oversize / n : NAN;
    out->invalid = st->inverted ? 1.0 + (double)st->inverted / n : 0.0;
    /* Feature resolution: the share of edges on curved curves spanning more than the limit
     * (ANSYS SmartSize's ANGL as a score rather than a rule). */
    out->curve_over = metric_curves_over(&st->curves, s->max_span_deg);
    out->resolution = st->curves.edges ? (double)out->curve_over / (double)st->curves.edges : NAN;
    /* The order of this sum is part of the result's last bit: keep it. */
    out->total = 0.0;
    out->nterms = 0;
    add_term(out, "element_quality", s->weights.quality, out->element_quality, -1);
    add_term(out, "resolution", s->weights.resolution, out->resolution, -1);
    add_term(out, "pattern", s->weights.pattern, out->pattern, -1);
    add_term(out, "element_count", s->weights.count, out->element_count, -1);
    add_term(out, "triangle", s->weights.triangle, out->triangle, -1);
    add_term(out, "oversize", s->weights.oversize, out->oversize, -1);
    add_term(out, "invalid", s->weights.invalid, out->invalid, -1);
    /* Regional statistics pair with the settings' regions by position; the daemon's clone key
     * holds the region definitions, so stored statistics match the settings they are scored
     * under. A region the statistics lack scores NAN and adds nothing. */
    out->nregions = s->nregions;
    for (size_t i = 0; i < s->nregions && i < REGIONS_MAX; i++) {
        out->regions[i] = i < st->nregions ? region_value(&s->regions[i], &st->regions[i]) : NAN;
        add_term(out, region_kind_name(s->regions[i].kind), s->regions[i].weight,
                 out->regions[i], (int)i);
    }
}
