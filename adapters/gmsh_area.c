/* gmsh_area.c: the Gmsh adapter's part of area jobs (gmsh_area.h): the topology an area job
 * plans with (curves, surfaces, the turns of each boundary at its vertices, physical surface
 * groups) and the evaluation child's restriction to one area with its curves' counts fixed.
 */
#include "gmsh_area.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <gmshc.h>

#include "../mesh/mesh_transition.h"

#define TOPOLOGY_MAX_SURFACES 160 /* past these the topology is left out of the inspection, */
#define TOPOLOGY_MAX_CURVES 640   /* whose text is bounded (worker_int.h) */
#define CURVE_LENGTH_SAMPLES 64
#define AREA_MAX_NODES 100000 /* a curve's nodes at most (the protocol's bound) */

/* A curve's length, as the polyline through CURVE_LENGTH_SAMPLES + 1 points of its
 * parametrization: phase 1 of an area job divides it into elements of the target size. */
static double curve_length(int tag)
{
    double *umin = NULL, *umax = NULL, *xyz = NULL, u[CURVE_LENGTH_SAMPLES + 1], len = -1;
    size_t nmin = 0, nmax = 0, nxyz = 0;
    int ierr = 0;
    gmshModelGetParametrizationBounds(1, tag, &umin, &nmin, &umax, &nmax, &ierr);
    if (!ierr && nmin == 1 && nmax == 1) {
        for (int i = 0; i <= CURVE_LENGTH_SAMPLES; i++)
            u[i] = umin[0] + (umax[0] - umin[0]) * i / CURVE_LENGTH_SAMPLES;
        gmshModelGetValue(1, tag, u, CURVE_LENGTH_SAMPLES + 1, &xyz, &nxyz, &ierr);
        if (!ierr && nxyz == 3 * (CURVE_LENGTH_SAMPLES + 1)) {
            len = 0;
            for (int i = 0; i < CURVE_LENGTH_SAMPLES; i++) {
                const double *a = xyz + 3 * i, *b = a + 3;
                len += sqrt((b[0] - a[0]) * (b[0] - a[0]) + (b[1] - a[1]) * (b[1] - a[1]) +
                            (b[2] - a[2]) * (b[2] - a[2]));
            }
        }
    }
    gmshFree(umin);
    gmshFree(umax);
    gmshFree(xyz);
    return len;
}

/* Curve `tag` walked in the direction of `sign`: its first and last point and its unit
 * direction there. 0, or -1 when Gmsh cannot say or a direction vanishes. */
static int curve_ends(int tag, int sign, double p[2][3], double t[2][3])
{
    double *umin = NULL, *umax = NULL, *xyz = NULL, *der = NULL, u[2];
    size_t nmin = 0, nmax = 0, nxyz = 0, nder = 0;
    int ierr = 0, rc = -1;
    gmshModelGetParametrizationBounds(1, tag, &umin, &nmin, &umax, &nmax, &ierr);
    if (!ierr && nmin == 1 && nmax == 1) {
        u[0] = sign > 0 ? umin[0] : umax[0];
        u[1] = sign > 0 ? umax[0] : umin[0];
        gmshModelGetValue(1, tag, u, 2, &xyz, &nxyz, &ierr);
        if (!ierr)
            gmshModelGetDerivative(1, tag, u, 2, &der, &nder, &ierr);
        if (!ierr && nxyz == 6 && nder == 6) {
            rc = 0;
            for (int e = 0; e < 2; e++) {
                double n = sqrt(der[3 * e] * der[3 * e] + der[3 * e + 1] * der[3 * e + 1] +
                                der[3 * e + 2] * der[3 * e + 2]);
                if (!(n > 0))
                    rc = -1;
                for (int k = 0; k < 3; k++) {
                    p[e][k] = xyz[3 * e + k];
                    t[e][k] = n > 0 ? (sign > 0 ? 1 : -1) * der[3 * e + k] / n : 0;
                }
            }
        }
    }
    gmshFree(umin);
    gmshFree(umax);
    gmshFree(xyz);
    gmshFree(der);
    return rc;
}

/* The turn of surface boundary `bnd` (dim-tag pairs, oriented, in loop order) at the end of
 * each of its curves, in whole degrees from the curve's direction to the next one's: 0 where
 * it runs straight on, 90 at a rectangle's corner; null where the next curve does not start
 * where this one ends (another loop) or a direction is unknown. What the plan finds a
 * four-sided area's corners with (proto/jobspec_area.h). */
static json_t *boundary_turns(const int *bnd, size_t nb)
{
    size_t n = nb / 2;
    double (*p)[2][3] = calloc(n + 1, sizeof *p), (*t)[2][3] = calloc(n + 1, sizeof *t);
    int *ok = calloc(n + 1, sizeof *ok);
    json_t *out = json_array();
    for (size_t k = 0; p && t && ok && k < n; k++)
        ok[k] = curve_ends(abs(bnd[2 * k + 1]), bnd[2 * k + 1] < 0 ? -1 : 1, p[k], t[k]) == 0;
    for (size_t k = 0; p && t && ok && out && k < n; k++) {
        size_t m = (k + 1) % n;
        double gap = 0, scale = 0, dot = 0;
        for (int c = 0; c < 3; c++) {
            gap += (p[k][1][c] - p[m][0][c]) * (p[k][1][c] - p[m][0][c]);
            scale += (p[k][1][c] - p[k][0][c]) * (p[k][1][c] - p[k][0][c]) +
                     (p[m][1][c] - p[m][0][c]) * (p[m][1][c] - p[m][0][c]);
            dot += t[k][1][c] * t[m][0][c];
        }
        if (!ok[k] || !ok[m] || sqrt(gap) > 1e-6 * (1 + sqrt(scale)))
            json_array_append_new(out, json_null());
        else
            json_array_append_new(out, json_integer(lround(acos(dot > 1 ? 1 : dot < -1 ? -1
                                                                                      : dot) *
                                                           180 / M_PI)));
    }
    free(p);
    free(t);
    free(ok);
    if (json_array_size(out) != n) {
        json_decref(out);
        return NULL;
    }
    return out;
}

/* What an area job plans with (proto/jobspec_area.h): every curve with its length, every
 * surface with its boundary curves, every physical surface group with its surfaces:
 *   {"curves": [[tag, length], ...], "surfaces": [[tag, [curve, ...]], ...],
 *    "turns": [[tag, [degrees or null, ...]], ...] (boundary_turns, one per boundary curve),
 *    "groups": {"name": [surface, ...], ...}}
 * NULL (and no topology reported) for a model past the bounds above or on a Gmsh error. */
json_t *gmsh_topology(void)
{
    int ierr = 0, *curves = NULL, *surfaces = NULL, *groups = NULL;
    size_t nc = 0, ns = 0, ng = 0;
    json_t *t = NULL, *jc = json_array(), *js = json_array(), *jg = json_object();
    json_t *jt = json_array();

    gmshModelGetEntities(&curves, &nc, 1, &ierr);
    if (!ierr)
        gmshModelGetEntities(&surfaces, &ns, 2, &ierr);
    if (ierr || !jc || !js || !jg || !jt || nc / 2 > TOPOLOGY_MAX_CURVES ||
        ns / 2 > TOPOLOGY_MAX_SURFACES)
        goto out;
    for (size_t i = 0; i < nc; i += 2) {
        double len = curve_length(curves[i + 1]);
        if (!(len >= 0))
            goto out;
        json_array_append_new(jc, json_pack("[i, f]", curves[i + 1], len));
    }
    for (size_t i = 0; i < ns; i += 2) {
        int *bnd = NULL;
        size_t nb = 0;
        json_t *list = json_array();
        json_t *turns = NULL;
        gmshModelGetBoundary(&surfaces[i], 2, &bnd, &nb, 0, 1, 0, &ierr);
        for (size_t k = 0; !ierr && list && k + 1 < nb; k += 2)
            json_array_append_new(list, json_integer(bnd[k + 1]));
        if (!ierr)
            turns = boundary_turns(bnd, nb);
        gmshFree(bnd);
        if (ierr || !list || !turns) {
            json_decref(list);
            json_decref(turns);
            goto out;
        }
        json_array_append_new(js, json_pack("[i, o]", surfaces[i + 1], list));
        json_array_append_new(jt, json_pack("[i, o]", surfaces[i + 1], turns));
    }
    gmshModelGetPhysicalGroups(&groups, &ng, 2, &ierr);
    for (size_t g = 0; !ierr && g + 1 < ng; g += 2) {
        char *name = NULL;
        int *tags = NULL;
        size_t nt = 0;
        json_t *list = json_array();
        gmshModelGetPhysicalName(2, groups[g + 1], &name, &ierr);
        if (!ierr)
            gmshModelGetEntitiesForPhysicalGroup(2, groups[g + 1], &tags, &nt, &ierr);
        for (size_t k = 0; !ierr && list && k < nt; k++)
            json_array_append_new(list, json_integer(tags[k]));
        if (!ierr && list && name && *name)
            json_object_set(jg, name, list);
        json_decref(list);
        gmshFree(name);
        gmshFree(tags);
    }
    if (!ierr)
        t = json_pack("{s:O, s:O, s:O, s:O}", "curves", jc, "surfaces", js, "turns", jt,
                      "groups", jg);
out:
    json_decref(jt);
    json_decref(jc);
    json_decref(js);
    json_decref(jg);
    gmshFree(curves);
    gmshFree(surfaces);
    gmshFree(groups);
    return t;
}

static int tag_in(int tag, const int *dimtags, size_t n)
{
    for (size_t i = 0; i + 1 < n; i += 2)
        if (abs(dimtags[i + 1]) == tag)
            return 1;
    return 0;
}

/* Removes the entities of dimension `dim` whose tags are not in keep[0..nkeep) (dim-tag
 * pairs, signs ignored), each alone (not recursive: what they bound stays). */
static int remove_except(int dim, const int *keep, size_t nkeep)
{
    int ierr = 0, *all = NULL;
    size_t n = 0;
    gmshModelGetEntities(&all, &n, dim, &ierr);
    for (size_t i = 0; !ierr && i + 1 < n; i += 2)
        if (!tag_in(all[i + 1], keep, nkeep))
            gmshModelRemoveEntities(&all[i], 2, 0, &ierr);
    gmshFree(all);
    return ierr;
}

/* Runs in the evaluation child before mesh() (adapter.h): only surface `area.surface` and the
 * curves and points that bound it stay in the model, and every curve listed in `area.curves`
 * ([[tag, nodes], ...]) gets that many nodes, evenly spaced (transfinite): two areas that share
 * a curve mesh it with the same nodes, which is what makes the assembled model conform
 * (daemon/sched_area.c). Removing the rest makes an evaluation cost its area alone.
 *
 * A curve of `area.free` is the area's own choice: divided by the size its parameters give
 * the area's interior, h = max(Mesh.MeshSizeMax, Mesh.MeshSizeMin) * Mesh.MeshSizeFactor
 * (Gmsh's order: the size bounded, then scaled; area.size, S, in MeshSizeMax's place when that
 * is unset, 1e21 or more). A free curve of a class of `area.classes` ({"curves": [tag, ...],
 * "step": 1 | 2}: curves that take one count, proto/jobspec_area.h) gets the fewest edges no
 * longer than h on the longest curve of its class, ceil(L / h), with step 2 the fewest of the
 * listed count's parity (so the classes that flip an area's parity keep it even); every curve
 * of the class so gets the same count, in whichever area it is computed. Any other free curve
 * gets round(L / h) edges, or with `area.even` the listed count plus the even number of edges
 * nearest that (so every area's boundary keeps the parity the plan gave it). */
static double area_size(const json_t *area, const json_t *params)
{
    double lo = json_number_value(json_object_get(params, "Mesh.MeshSizeMin"));
    double hi = json_number_value(json_object_get(params, "Mesh.MeshSizeMax"));
    double f = json_number_value(json_object_get(params, "Mesh.MeshSizeFactor"));
    double h = json_number_value(json_object_get(area, "size"));
    if (hi > 0 && hi < 1e21)
        h = hi;
    if (h < lo)
        h = lo;
    return h * (f > 0 ? f : 1);
}

/* The class of area.classes that has curve `tag`, or NULL. */
static const json_t *class_of(const json_t *area, int tag)
{
    size_t i, k;
    const json_t *cl, *t;
    json_array_foreach(json_object_get(area, "classes"), i, cl)
        json_array_foreach(json_object_get(cl, "curves"), k, t)
            if (json_integer_value(t) == tag)
                return cl;
    return NULL;
}

static long free_nodes(int tag, long nodes, const json_t *area, const json_t *params)
{
    const json_t *cl = class_of(area, tag), *t;
    double h = area_size(area, params), len = cl ? 0 : curve_length(tag);
    size_t k;
    long d;
    json_array_foreach(json_object_get(cl, "curves"), k, t) {
        double l = curve_length((int)json_integer_value(t)); /* -1: not in the model */
        if (l > len)
            len = l;
    }
    if (!(h > 0) || !(len > 0))
        return nodes;
    double want = len / h;
    if (want > AREA_MAX_NODES)
        want = AREA_MAX_NODES;
    if (cl) {
        d = (long)ceil(want - 1e-9);
        if (json_integer_value(json_object_get(cl, "step")) == 2 && (d - (nodes - 1)) % 2)
            d++;
        while (d < 1)
            d += 2;
    } else if (json_is_true(json_object_get(area, "even"))) {
        d = nodes - 1 + 2 * lround((want - (double)(nodes - 1)) / 2);
        while (d < 1)
            d += 2;
    } else {
        d = lround(want) < 1 ? 1 : lround(want);
    }
    return d + 1;
}

/* The nodes restrict_area gives boundary curve `tag` of `area` (its listed count, or its own
 * choice when free), 0 when the area does not list it. */
static long area_curve_nodes(int tag, const json_t *area, const json_t *params)
{
    size_t i, f;
    const json_t *c, *ft;
    json_array_foreach(json_object_get(area, "curves"), i, c)
        if (abs((int)json_integer_value(json_array_get(c, 0))) == tag) {
            long nodes = (long)json_integer_value(json_array_get(c, 1));
            json_array_foreach(json_object_get(area, "free"), f, ft)
                if (json_integer_value(ft) == tag)
                    return free_nodes(tag, nodes, area, params);
            return nodes;
        }
    return 0;
}

/* The point curves a and b (tags) share, 0 when none. */
static int common_point(int a, int b)
{
    int ca[2] = {1, a}, cb[2] = {1, b}, *pa = NULL, *pb = NULL, r = 0, ierr = 0;
    size_t na = 0, nb = 0;
    gmshModelGetBoundary(ca, 2, &pa, &na, 0, 0, 0, &ierr);
    if (!ierr)
        gmshModelGetBoundary(cb, 2, &pb, &nb, 0, 0, 0, &ierr);
    for (size_t i = 1; !ierr && !r && i < na; i += 2)
        for (size_t k = 1; !r && k < nb; k += 2)
            if (abs(pa[i]) == abs(pb[k]))
                r = abs(pa[i]);
    gmshFree(pa);
    gmshFree(pb);
    return r;
}

/* With `area.mapped` ([side 0..3 of each entry of area.curves, in its order]: the plan's four
 * sides, proto/jobspec_area.h), an area whose opposite sides got equal numbers of edges is
 * meshed as a structured grid: a transfinite surface on the corners where the sides meet, the
 * mapped mesh of its four sides (quadrangles where the parameters recombine). An area whose
 * sides do not match (a free curve's own choice, the user's counts) or whose boundary is not
 * one loop of distinct curves keeps the free mesher. With `area.transition` an area whose
 * sides are one pair equal and the other an even number of edges apart is a structured
 * transition instead (transition_mesh, once the area is alone in the model).
 * 0, 1 for a transition, or -1 with err. */
static int map_area(int surface, const json_t *area, const json_t *params, char *err,
                    size_t errlen)
{
    const json_t *sides = json_object_get(area, "mapped"), *curves = json_object_get(area,
                                                                                 "curves");
    size_t n = json_array_size(curves), k, nc = 0;
    long edges[4] = {0, 0, 0, 0};
    int corners[4], ierr = 0;
    if (n < 4 || json_array_size(sides) != n)
        return 0;
    for (k = 0; k < n; k++) {
        int tag = abs((int)json_integer_value(json_array_get(json_array_get(curves, k), 0)));
        long s = (long)json_integer_value(json_array_get(sides, k));
        long nodes = area_curve_nodes(tag, area, params);
        if (s < 0 || s > 3 || nodes < 2)
            return 0;
        edges[s] += nodes - 1;
    }
    /* a transition (area.transition): one pair equal, the other apart as one fits */
    int transition = 0;
    if (edges[0] != edges[2] || edges[1] != edges[3]) {
        int r = edges[0] == edges[2] ? 0 : 1; /* the equal pair, if any */
        long a = edges[r + 1], b = edges[(r + 3) % 4];
        if (!json_is_true(json_object_get(area, "transition")) ||
            edges[r] != edges[r + 2] ||
            !mesh_transition_fits(edges[r], a < b ? a : b, a < b ? b : a))
            return 0;
        transition = 1;
    }
    /* one loop (each curve meets the next: a hole's loop does not; a seam, one curve twice,
     * is a closed surface's: Gmsh aborts on those), its corners where a side ends */
    for (k = 0; k < n; k++)
        for (size_t m = k + 1; m < n; m++)
            if (abs((int)json_integer_value(json_array_get(json_array_get(curves, k), 0))) ==
                abs((int)json_integer_value(json_array_get(json_array_get(curves, m), 0))))
                return 0;
    for (k = 0; k < n; k++) {
        size_t m = (k + 1) % n;
        int p = common_point(
            abs((int)json_integer_value(json_array_get(json_array_get(curves, k), 0))),
            abs((int)json_integer_value(json_array_get(json_array_get(curves, m), 0))));
        if (!p)
            return 0;
        if (json_integer_value(json_array_get(sides, k)) ==
            json_integer_value(json_array_get(sides, m)))
            continue;
        if (nc == 4)
            return 0;
        corners[nc++] = p;
    }
    if (nc != 4)
        return 0;
    if (transition)
        return 1;
    gmshModelMeshSetTransfiniteSurface(surface, "Left", corners, 4, &ierr);
    if (ierr) {
        gmsh_last_error(err, errlen, "area: cannot map the surface");
        return -1;
    }
    return 0;
}

/* ---- a structured transition: opposite sides two, four, ... edges apart ---- */

/* The loop of a four-sided area's boundary nodes after the 1D mesh: node tags, their
 * coordinates and their parameters on the surface, in the boundary's order, and where each
 * side starts (the index of its first corner). */
struct area_loop {
    size_t *tags;
    double *xyz, *uv;
    size_t n, cap;
    size_t start[4];
};

static int loop_push(struct area_loop *l, size_t tag, const double *xyz)
{
    if (l->n == l->cap) {
        size_t cap = l->cap ? 2 * l->cap : 64;
        size_t *t = realloc(l->tags, cap * sizeof *t);
        if (t)
            l->tags = t;
        double *x = realloc(l->xyz, 3 * cap * sizeof *x);
        if (x)
            l->xyz = x;
        if (!t || !x)
            return -1;
        l->cap = cap;
    }
    l->tags[l->n] = tag;
    memcpy(&l->xyz[3 * l->n++], xyz, 3 * sizeof *xyz);
    return 0;
}

/* One node of a point, and the interior nodes of a curve in the loop's direction: away from
 * the node loop_point put last (the plan's curve tags carry no orientation). */
static int loop_point(struct area_loop *l, int point)
{
    size_t *tags = NULL, nt = 0, nc = 0, np = 0;
    double *coord = NULL, *param = NULL;
    int ierr = 0, rc = -1;
    gmshModelMeshGetNodes(&tags, &nt, &coord, &nc, &param, &np, 0, point, 0, 0, &ierr);
    if (!ierr && nt == 1 && nc == 3)
        rc = loop_push(l, tags[0], coord);
    gmshFree(tags);
    gmshFree(coord);
    gmshFree(param);
    return rc;
}

static double dist2(const double *a, const double *b)
{
    return (a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
           (a[2] - b[2]) * (a[2] - b[2]);
}

static int loop_curve(struct area_loop *l, int tag)
{
    size_t *tags = NULL, nt = 0, nc = 0, np = 0, *order = NULL;
    double *coord = NULL, *param = NULL;
    int ierr = 0, rc = -1;
    gmshModelMeshGetNodes(&tags, &nt, &coord, &nc, &param, &np, 1, tag, 0, 1, &ierr);
    if (ierr || nc != 3 * nt || np != nt || !(order = malloc((nt + 1) * sizeof *order)))
        goto out;
    /* by parameter (insertion: a curve has few nodes) */
    for (size_t i = 0; i < nt; i++) {
        size_t k = i;
        for (; k > 0 && param[order[k - 1]] > param[i]; k--)
            order[k] = order[k - 1];
        order[k] = i;
    }
    const double *from = &l->xyz[3 * (l->n - 1)];
    int sign = nt < 2 || dist2(&coord[3 * order[0]], from) <=
                             dist2(&coord[3 * order[nt - 1]], from) ? 1 : -1;
    rc = 0;
    for (size_t i = 0; rc == 0 && i < nt; i++) {
        size_t k = order[sign > 0 ? i : nt - 1 - i];
        rc = loop_push(l, tags[k], &coord[3 * k]);
    }
out:
    free(order);
    gmshFree(tags);
    gmshFree(coord);
    gmshFree(param);
    return rc;
}

/* The boundary of `surface` (entries of `curves` with their `sides`, in loop order) as
 * meshed: 0, or -1 when it is not one loop of four sides or Gmsh cannot say. */
static int area_loop_read(struct area_loop *l, int surface, const json_t *curves,
                          const json_t *sides)
{
    size_t n = json_array_size(curves);
    int seen = 0;
    for (size_t k = 0; k < n; k++) {
        int tag = (int)json_integer_value(json_array_get(json_array_get(curves, k), 0));
        int prev = (int)json_integer_value(json_array_get(json_array_get(curves, (k + n - 1) % n),
                                                          0));
        int side = (int)json_integer_value(json_array_get(sides, k));
        int point = common_point(abs(prev), abs(tag));
        if (!point || side < 0 || side > 3)
            return -1;
        if (side != json_integer_value(json_array_get(sides, (k + n - 1) % n))) {
            if (seen & (1 << side))
                return -1;
            seen |= 1 << side;
            l->start[side] = l->n;
        }
        if (loop_point(l, point) || loop_curve(l, abs(tag)))
            return -1;
    }
    if (seen != 15)
        return -1;
    double *uv = NULL;
    size_t nuv = 0;
    int ierr = 0;
    gmshModelGetParametrization(2, surface, l->xyz, 3 * l->n, &uv, &nuv, &ierr);
    if (ierr || nuv != 2 * l->n) {
        gmshFree(uv);
        return -1;
    }
    if (!(l->uv = malloc(nuv * sizeof *l->uv))) {
        gmshFree(uv);
        return -1;
    }
    memcpy(l->uv, uv, nuv * sizeof *uv);
    gmshFree(uv);
    return 0;
}

static void area_loop_free(struct area_loop *l)
{
    free(l->tags);
    free(l->xyz);
    free(l->uv);
}

/* The largest node tag of the model's mesh. */
static size_t max_node_tag(void)
{
    size_t *tags = NULL, nt = 0, nc = 0, np = 0, top = 0;
    double *coord = NULL, *param = NULL;
    int ierr = 0;
    gmshModelMeshGetNodes(&tags, &nt, &coord, &nc, &param, &np, -1, -1, 0, 0, &ierr);
    for (size_t i = 0; !ierr && i < nt; i++)
        if (tags[i] > top)
            top = tags[i];
    gmshFree(tags);
    gmshFree(coord);
    gmshFree(param);
    return top;
}

/* Meshes `surface` (alone in the model, its curves' counts fixed) as the structured
 * transition of mesh/mesh_transition.h: one pair of opposite sides (`sides`, the plan's) with
 * equal edges, the other 2 k apart. Its 1D mesh is generated here and the surface's nodes and
 * quadrangles are added to it (counter-clockwise in the surface's parameters, as Gmsh's own
 * grids); Mesh.MeshOnlyEmpty keeps the mesher's 2D pass off it. 0, or -1 with err. */
static int transition_mesh(int surface, const json_t *curves, const json_t *sides, char *err,
                           size_t errlen)
{
    struct area_loop l = {0};
    struct mesh_transition t = {0};
    double *xyz = NULL, *runs = NULL;
    size_t nxyz = 0, *ids = NULL, *quads = NULL;
    int ierr = 0, rc = -1;
    long e[4];

    gmshModelMeshGenerate(1, &ierr);
    if (ierr || area_loop_read(&l, surface, curves, sides) != 0) {
        gmsh_last_error(err, errlen, "area: cannot read the boundary of a transition");
        goto out;
    }
    for (int k = 0; k < 4; k++)
        e[k] = (long)((l.start[(k + 1) % 4] + l.n - l.start[k]) % l.n);
    int r = e[0] == e[2] && e[1] != e[3] ? 0 : 1; /* the bottom: a side of the equal pair */
    long nl = e[(r + 3) % 4], nr = e[(r + 1) % 4], m = e[r];
    long nf = nl < nr ? nl : nr, nm = nl < nr ? nr : nl;
    if (e[r] != e[(r + 2) % 4] || !mesh_transition_fits(m, nf, nm)) {
        snprintf(err, errlen, "area: surface %d's sides (%ld, %ld, %ld, %ld edges) take no "
                 "transition", surface, e[0], e[1], e[2], e[3]);
        goto out;
    }
    /* corners c0..c3 along the loop from the bottom's start: the bottom runs c0 to c1, the
     * right side c1 to c2, the top c2 to c3, the left side c3 to c0; xi = 0 is the few side */
    size_t c0 = l.start[r], c1 = l.start[(r + 1) % 4], c2 = l.start[(r + 2) % 4];
    size_t c3 = l.start[(r + 3) % 4];
    size_t at[4], len[4] = {(size_t)m, (size_t)m, (size_t)nf, (size_t)nm};
    int dir[4];
    if (nl < nr) {
        at[MT_BOTTOM] = c0, at[MT_TOP] = c3, at[MT_FEW] = c0, at[MT_MANY] = c1;
        dir[MT_BOTTOM] = 1, dir[MT_TOP] = -1, dir[MT_FEW] = -1, dir[MT_MANY] = 1;
    } else {
        at[MT_BOTTOM] = c1, at[MT_TOP] = c2, at[MT_FEW] = c1, at[MT_MANY] = c0;
        dir[MT_BOTTOM] = -1, dir[MT_TOP] = 1, dir[MT_FEW] = 1, dir[MT_MANY] = -1;
    }
    size_t off[5] = {0};
    for (int k = 0; k < 4; k++)
        off[k + 1] = off[k] + len[k] + 1;
    runs = malloc(2 * off[4] * sizeof *runs);
    ids = malloc(off[4] * sizeof *ids); /* loop index of each run's points */
    if (!runs || !ids)
        goto nomem;
    for (int k = 0; k < 4; k++)
        for (size_t i = 0; i <= len[k]; i++) {
            size_t li = (at[k] + l.n + (dir[k] > 0 ? i : l.n - i % l.n)) % l.n;
            ids[off[k] + i] = li;
            memcpy(&runs[2 * (off[k] + i)], &l.uv[2 * li], 2 * sizeof *runs);
        }
    int brc = mesh_transition_build(&t, runs + 2 * off[MT_BOTTOM], runs + 2 * off[MT_TOP],
                                    runs + 2 * off[MT_FEW], runs + 2 * off[MT_MANY], m, nf, nm);
    if (brc != 0)
        goto nomem;
    /* node ids to tags: the boundary's from the loop, the interior's new */
    size_t first = max_node_tag() + 1, *tag_of = malloc(t.nboundary * sizeof *tag_of);
    size_t *new_tags = malloc((t.ninterior + 1) * sizeof *new_tags);
    quads = malloc(4 * t.nquads * sizeof *quads);
    if (!tag_of || !new_tags || !quads) {
        free(tag_of);
        free(new_tags);
        goto nomem;
    }
    for (int k = 0; k < 4; k++)
        for (long i = 0; i <= (long)len[k]; i++)
            tag_of[mesh_transition_id(&t, (enum mesh_transition_run)k, i)] =
                l.tags[ids[off[k] + (size_t)i]];
    for (size_t i = 0; i < t.ninterior; i++)
        new_tags[i] = first + i;
    /* the orientation: the sign of the summed area in the surface's parameters */
    double turn = 0;
    for (size_t q = 0; q < t.nquads; q++)
        for (int v = 0; v < 4; v++) {
            const double *p[2];
            for (int w = 0; w < 2; w++) {
                size_t id = t.quads[4 * q + (v + w) % 4];
                p[w] = id < t.nboundary ? NULL : &t.uv[2 * (id - t.nboundary)];
                for (int k = 0; !p[w] && k < 4; k++)
                    for (long i = 0; !p[w] && i <= (long)len[k]; i++)
                        if (mesh_transition_id(&t, (enum mesh_transition_run)k, i) == id)
                            p[w] = &runs[2 * (off[k] + (size_t)i)];
            }
            turn += p[0][0] * p[1][1] - p[1][0] * p[0][1];
        }
    for (size_t q = 0; q < t.nquads; q++)
        for (int v = 0; v < 4; v++) {
            size_t id = t.quads[4 * q + (turn < 0 ? (4 - v) % 4 : v)];
            quads[4 * q + v] = id < t.nboundary ? tag_of[id] : new_tags[id - t.nboundary];
        }
    free(tag_of);
    if (t.ninterior) {
        gmshModelGetValue(2, surface, t.uv, 2 * t.ninterior, &xyz, &nxyz, &ierr);
        if (!ierr && nxyz == 3 * t.ninterior)
            gmshModelMeshAddNodes(2, surface, new_tags, t.ninterior, xyz, nxyz, t.uv,
                                  2 * t.ninterior, &ierr);
    }
    free(new_tags);
    if (!ierr)
        gmshModelMeshAddElementsByType(surface, 3, NULL, 0, quads, 4 * t.nquads, &ierr);
    if (!ierr)
        gmshOptionSetNumber("Mesh.MeshOnlyEmpty", 1, &ierr);
    if (ierr) {
        gmsh_last_error(err, errlen, "area: cannot add a transition's mesh");
        goto out;
    }
    rc = 0;
    goto out;
nomem:
    snprintf(err, errlen, "area: out of memory building a transition");
out:
    gmshFree(xyz);
    free(runs);
    free(ids);
    free(quads);
    mesh_transition_free(&t);
    area_loop_free(&l);
    return rc;
}

int gmsh_restrict_area(void *handle, const json_t *area, const json_t *params, char *err,
                       size_t errlen)
{
    int ierr = 0, *bnd = NULL, *pts = NULL, st[2] = {2, 0};
    size_t nb = 0, np = 0, i;
    json_t *c;
    int rc = -1;

    gmshModelSetCurrent(handle, &ierr);
    st[1] = (int)json_integer_value(json_object_get(area, "surface"));
    if (ierr || !json_is_integer(json_object_get(area, "surface"))) {
        snprintf(err, errlen, "area: geometry model %s is gone or no surface given",
                 (const char *)handle);
        return -1;
    }
    gmshModelGetBoundary(st, 2, &bnd, &nb, 0, 0, 0, &ierr);
    if (ierr || nb == 0) {
        snprintf(err, errlen, "area: the geometry has no surface %d", st[1]);
        goto out;
    }
    json_array_foreach(json_object_get(area, "curves"), i, c) {
        int tag = (int)json_integer_value(json_array_get(c, 0));
        int nodes = (int)json_integer_value(json_array_get(c, 1));
        if (nodes < 2 || !tag_in(abs(tag), bnd, nb))
            continue; /* a curve of another area: removed below */
        size_t f;
        json_t *ft;
        json_array_foreach(json_object_get(area, "free"), f, ft)
            if (json_integer_value(ft) == abs(tag)) {
                nodes = (int)free_nodes(abs(tag), nodes, area, params);
                break;
            }
        gmshModelMeshSetTransfiniteCurve(abs(tag), nodes, "Progression", 1.0, &ierr);
        if (ierr) {
            gmsh_last_error(err, errlen, "area: cannot fix the nodes of a curve");
            goto out;
        }
    }
    int mapped = map_area(st[1], area, params, err, errlen);
    if (mapped < 0)
        goto out;
    gmshModelGetBoundary(bnd, nb, &pts, &np, 0, 0, 0, &ierr);
    if (ierr || remove_except(3, NULL, 0) || remove_except(2, st, 2) ||
        remove_except(1, bnd, nb) || remove_except(0, pts, np)) {
        gmsh_last_error(err, errlen, "area: cannot keep surface alone");
        goto out;
    }
    if (mapped == 1 && transition_mesh(st[1], json_object_get(area, "curves"),
                                       json_object_get(area, "mapped"), err, errlen) != 0)
        goto out;
    rc = 0;
out:
    gmshFree(bnd);
    gmshFree(pts);
    return rc;
}

