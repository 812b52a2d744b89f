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

/* What an area job plans with (proto/jobspec_area.h): every curve with its length, every
 * surface with its boundary curves, every physical surface group with its surfaces:
 *   {"curves": [[tag, length], ...], "surfaces": [[tag, [curve, ...]], ...],
 *    "groups": {"name": [surface, ...], ...}}
 * NULL (and no topology reported) for a model past the bounds above or on a Gmsh error. */
json_t *gmsh_topology(void)
{
    int ierr = 0, *curves = NULL, *surfaces = NULL, *groups = NULL;
    size_t nc = 0, ns = 0, ng = 0;
    json_t *t = NULL, *jc = json_array(), *js = json_array(), *jg = json_object();

    gmshModelGetEntities(&curves, &nc, 1, &ierr);
    if (!ierr)
        gmshModelGetEntities(&surfaces, &ns, 2, &ierr);
    if (ierr || !jc || !js || !jg || nc / 2 > TOPOLOGY_MAX_CURVES ||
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
        gmshModelGetBoundary(&surfaces[i], 2, &bnd, &nb, 0, 1, 0, &ierr);
        for (size_t k = 0; !ierr && list && k + 1 < nb; k += 2)
            json_array_append_new(list, json_integer(bnd[k + 1]));
        gmshFree(bnd);
        if (ierr || !list) {
            json_decref(list);
            goto out;
        }
        json_array_append_new(js, json_pack("[i, o]", surfaces[i + 1], list));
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
        t = json_pack("{s:O, s:O, s:O}", "curves", jc, "surfaces", js, "groups", jg);
out:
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
 * is unset, 1e21 or more), into round(L / h) edges, or with
 * `area.even` into the listed count plus the even number of edges nearest that (so every
 * area's boundary keeps the parity the plan gave it). */
static long free_nodes(int tag, long nodes, const json_t *area, const json_t *params)
{
    double lo = json_number_value(json_object_get(params, "Mesh.MeshSizeMin"));
    double hi = json_number_value(json_object_get(params, "Mesh.MeshSizeMax"));
    double f = json_number_value(json_object_get(params, "Mesh.MeshSizeFactor"));
    double h = json_number_value(json_object_get(area, "size")), len = curve_length(tag);
    long d;
    if (hi > 0 && hi < 1e21)
        h = hi;
    if (h < lo)
        h = lo;
    h *= f > 0 ? f : 1;
    if (!(h > 0) || !(len > 0))
        return nodes;
    double want = len / h;
    if (want > AREA_MAX_NODES)
        want = AREA_MAX_NODES;
    if (json_is_true(json_object_get(area, "even"))) {
        d = nodes - 1 + 2 * lround((want - (double)(nodes - 1)) / 2);
        while (d < 1)
            d += 2;
    } else {
        d = lround(want) < 1 ? 1 : lround(want);
    }
    return d + 1;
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
    gmshModelGetBoundary(bnd, nb, &pts, &np, 0, 0, 0, &ierr);
    if (ierr || remove_except(3, NULL, 0) || remove_except(2, st, 2) ||
        remove_except(1, bnd, nb) || remove_except(0, pts, np)) {
        gmsh_last_error(err, errlen, "area: cannot keep surface alone");
        goto out;
    }
    rc = 0;
out:
    gmshFree(bnd);
    gmshFree(pts);
    return rc;
}

