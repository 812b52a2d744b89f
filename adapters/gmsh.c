/* gmsh.c: the Gmsh adapter — libgmsh's C API turns a geometry (.geo, STEP, BREP, IGES) and
 * mesh options into a 2D surface mesh. Scoring, limits and the protocol are worker.c's.
 *
 * Each loaded geometry is its own Gmsh model (named "meshtune-N"), so a worker can keep several
 * and mesh any of them; the evaluation child makes one current and meshes it.
 */
#define _GNU_SOURCE
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <unistd.h>

#include <gmshc.h>

#include "adapter.h"
#include "gmsh_area.h"

static const double algorithm_values[] = {1, 2, 5, 6, 7, 9};
/* 8 (Frontal-Delaunay for quads) segfaults in Debian's 4.8.4: accepted, never proposed. */
static const double algorithm_extra[] = {8};
static const double recombination_values[] = {0, 1, 2, 3};
static const double subdivision_values[] = {0, 1, 3};
static const double subdivision_extra[] = {2};

/* Defaults are Gmsh 4.8.4's own (read with gmshOptionGetNumber after gmshInitialize;
 * tests/test_worker_gmsh.c checks describe against the library). */
static const struct adapter_param gmsh_space[] = {
    {.name = "Mesh.MeshSizeFactor", .type = PARAM_REAL, .min = 0.05, .max = 20, .def = 1,
     .meaning = "factor applied to every mesh element size (FAC)"},
    {.name = "Mesh.MeshSizeMin", .type = PARAM_REAL, .min = 0, .max = 1e22, .def = 0,
     .relative = 1,
     .meaning = "minimum element size (ESIZE lower bound); may be relative to metric.size"},
    {.name = "Mesh.MeshSizeMax", .type = PARAM_REAL, .min = 0, .max = 1e22, .def = 1e22,
     .relative = 1,
     .meaning = "maximum element size (ESIZE); may be relative to metric.size"},
    {.name = "Mesh.MeshSizeFromCurvature", .type = PARAM_INT, .min = 0, .max = 120, .def = 0,
     .meaning = "elements per 2*pi of curvature, 0 = off (ANGL)"},
    {.name = "Mesh.MeshSizeExtendFromBoundary", .type = PARAM_BOOL, .min = 0, .max = 1,
     .def = 1,
     .meaning = "extend element sizes from the boundary into the surface"},
    {.name = "Mesh.Algorithm", .type = PARAM_CATEGORICAL,
     .values = algorithm_values, .nvalues = 6, .def = 6,
     .extra_values = algorithm_extra, .nextra = 1,
     .meaning = "2D algorithm: 1 MeshAdapt, 2 Automatic, 5 Delaunay, 6 Frontal-Delaunay, "
                "7 BAMG, 9 Packing of parallelograms (8 Frontal-Delaunay for quads: accepted, "
                "crashes 4.8.4)"},
    {.name = "Mesh.RecombineAll", .type = PARAM_BOOL, .min = 0, .max = 1, .def = 0,
     .meaning = "recombine triangles into quadrangles on every surface"},
    {.name = "Mesh.RecombinationAlgorithm", .type = PARAM_CATEGORICAL,
     .values = recombination_values, .nvalues = 4, .def = 1,
     .meaning = "0 simple, 1 Blossom, 2 simple full-quad, 3 Blossom full-quad"},
    {.name = "Mesh.RecombineOptimizeTopology", .type = PARAM_INT, .min = 0, .max = 20, .def = 5,
     .meaning = "topological optimization passes of recombined meshes"},
    {.name = "Mesh.Smoothing", .type = PARAM_INT, .min = 0, .max = 20, .def = 1,
     .meaning = "Laplacian smoothing steps applied to the final mesh"},
    {.name = "Mesh.SubdivisionAlgorithm", .type = PARAM_CATEGORICAL,
     .values = subdivision_values, .nvalues = 3, .def = 0,
     .extra_values = subdivision_extra, .nextra = 1,
     .meaning = "0 none, 1 split into all quadrangles, 3 barycentric (2, all hexahedra, also "
                "accepted)"},
};

#define GMSH_NPARAMS (sizeof gmsh_space / sizeof gmsh_space[0])

static unsigned model_counter;

/* Whether the model the load left had a mesh (a .geo may mesh while it loads): a fresh child
 * meshes over it, which a child that cleared its last mesh could not do again. The geometry's
 * process loads one model. */
static int loaded_with_mesh;

void gmsh_last_error(char *err, size_t errlen, const char *what)
{
    char *msg = NULL;
    int ierr = 0;
    gmshLoggerGetLastError(&msg, &ierr);
    if (msg && *msg)
        snprintf(err, errlen, "%s: %s", what, msg);
    else
        snprintf(err, errlen, "%s", what);
    gmshFree(msg);
}

/* The settings every request shares, applied after every option reset. AbortOnError=2 makes
 * errors come back through ierr (gmshInitialize sets it; a reset would clear it). */
static void gmsh_fixed_options(void)
{
    int ierr;
    /* Warnings and errors reach the worker's log (the daemon's); Gmsh's progress messages
     * ("Info    : Meshing 1D...", a dozen per evaluation) only when the daemon runs with
     * --verbose, which the worker passes on as MESHTUNE_VERBOSE (adapters/PROTOCOL.md). */
    const char *verbose = getenv("MESHTUNE_VERBOSE");
    gmshOptionSetNumber("General.Terminal", 1, &ierr);
    gmshOptionSetNumber("General.Verbosity", verbose && !strcmp(verbose, "1") ? 5 : 2, &ierr);
    gmshOptionSetNumber("General.AbortOnError", 2, &ierr);
    gmshOptionSetNumber("General.NumThreads", 1, &ierr);
    gmshOptionSetNumber("Mesh.MaxNumThreads2D", 1, &ierr);
}

/* Puts every option back to Gmsh's default: a .geo may set options while it loads, and they
 * would otherwise leak into the evaluations of every geometry loaded later. The C API of 4.8.4
 * has no call for this; the .geo command `Delete Options;` (ReInitOptions) does it, so we merge
 * a one-line script from a memfd: nothing on disk, nothing to clean up, and nothing the sandbox
 * must let the geometry process create (it may not write in /tmp, where tmpfile() would). */
static int gmsh_reset_options(char *err, size_t errlen)
{
    static const char script[] = "Delete Options;\n";
    int fd = memfd_create("meshtune-reset-options.geo", MFD_CLOEXEC);
    if (fd < 0 || write(fd, script, sizeof script - 1) != (ssize_t)(sizeof script - 1)) {
        snprintf(err, errlen, "cannot create the option-reset script");
        if (fd >= 0)
            close(fd);
        return -1;
    }
    char path[64];
    snprintf(path, sizeof path, "/proc/self/fd/%d", fd);
    int ierr = 0;
    gmshMerge(path, &ierr);
    close(fd);
    gmsh_fixed_options();
    if (ierr) {
        gmsh_last_error(err, errlen, "cannot reset Gmsh's options");
        return -1;
    }
    return 0;
}

static int gmsh_init(int argc, char **argv, char *err, size_t errlen)
{
    if (argc > 1) {
        snprintf(err, errlen, "unknown argument %s", argv[1]);
        return -1;
    }
    int ierr = 0;
    gmshInitialize(0, NULL, 0, &ierr);
    if (ierr) {
        snprintf(err, errlen, "gmshInitialize failed");
        return -1;
    }
    gmsh_fixed_options();
    return 0;
}

static void gmsh_version(char *buf, size_t len)
{
    char *v = NULL;
    int ierr = 0;
    gmshOptionGetString("General.Version", &v, &ierr);
    snprintf(buf, len, "%s", v && !ierr ? v : "unknown");
    gmshFree(v);
}

static const struct adapter_param *gmsh_params(size_t *n)
{
    *n = GMSH_NPARAMS;
    return gmsh_space;
}

/* What libgmsh reads as a model with surfaces (a .msh is a mesh, not a geometry to mesh). */
static const char *const gmsh_format_list[] = {"geo", "step", "stp", "brep", "iges", "igs",
                                               NULL};

static const char *const *gmsh_formats(void)
{
    return gmsh_format_list;
}

/* A .geo is a script: the daemon checks it when it is submitted. */
static const char *gmsh_script_check(void)
{
    return "geo";
}

/* The worker loads only files of gmsh_formats (worker_geometry.c). */
static int gmsh_load(const char *path, void **handle, char *err, size_t errlen)
{
    /* No .geo check here: the daemon checks a .geo when it is submitted (daemon/methods.c),
     * and this runs in the geometry's sandboxed process (adapters/sandbox.h), which must be
     * safe whatever the script says; the check is not what makes it so. */

    char name[32];
    snprintf(name, sizeof name, "meshtune-%u", ++model_counter);
    int ierr = 0;
    gmshModelAdd(name, &ierr);
    if (ierr) {
        gmsh_last_error(err, errlen, "cannot create a Gmsh model");
        return -1;
    }
    gmshMerge(path, &ierr);
    int rc = -1;
    if (ierr) {
        gmsh_last_error(err, errlen, "Gmsh cannot read it");
        goto out;
    }
    int *dimtags = NULL;
    size_t ndimtags = 0;
    gmshModelGetEntities(&dimtags, &ndimtags, 2, &ierr);
    gmshFree(dimtags);
    if (ierr || ndimtags == 0) {
        snprintf(err, errlen, "the geometry has no surface to mesh");
        goto out;
    }
    size_t *ntags = NULL, nn = 0, nc = 0, np = 0;
    double *coord = NULL, *param = NULL;
    gmshModelMeshGetNodes(&ntags, &nn, &coord, &nc, &param, &np, -1, -1, 0, 0, &ierr);
    loaded_with_mesh = !ierr && nn > 0;
    gmshFree(ntags);
    gmshFree(coord);
    gmshFree(param);
    *handle = strdup(name);
    rc = *handle ? 0 : -1;
    if (rc)
        snprintf(err, errlen, "out of memory");
out:
    if (rc) {
        gmshModelSetCurrent(name, &ierr);
        gmshModelRemove(&ierr);
    }
    char rerr[256];
    if (gmsh_reset_options(rerr, sizeof rerr) != 0 && rc == 0) {
        snprintf(err, errlen, "%s", rerr);
        free(*handle);
        *handle = NULL;
        gmshModelSetCurrent(name, &ierr);
        gmshModelRemove(&ierr);
        rc = -1;
    }
    return rc;
}

static void gmsh_unload(void *handle)
{
    int ierr = 0;
    if (!handle)
        return;
    gmshModelSetCurrent(handle, &ierr);
    if (!ierr)
        gmshModelRemove(&ierr);
    free(handle);
}

/* Node tag -> index in the mesh, dense because Gmsh numbers nodes 1..N after meshing. */
struct node_map {
    uint32_t *index;
    size_t ntags;
};

#define SPAN_SAMPLES 4 /* sub-intervals per edge: turns past 180 degrees add up, not cancel */

/* Exact spans of the line elements others[first..] of curve `tag` (mesh.h: mesh_other.span):
 * the angle the CAD curve's tangent turns through between an element's end nodes, summed over
 * SPAN_SAMPLES sub-intervals of their parametric coordinates. Elements whose nodes have no
 * parametric coordinate keep NAN (the metric estimates them). Best effort: a Gmsh error here
 * leaves the estimate, it does not fail the evaluation. */
static void curve_spans(struct mesh *out, int tag, size_t first, const struct node_map *map)
{
    size_t *tags = NULL, nt = 0, nc = 0, np = 0, nmin = 0, nmax = 0, nd = 0, nu = 0;
    double *coord = NULL, *param = NULL, *umin = NULL, *umax = NULL, *d = NULL, *u = NULL;
    double *u_of = NULL, period = 0;
    int ierr = 0, *bnd = NULL, dt[2] = {1, tag};
    size_t nbnd = 0;

    if (first >= out->nothers)
        return;
    gmshModelMeshGetNodes(&tags, &nt, &coord, &nc, &param, &np, 1, tag, 1, 1, &ierr);
    if (ierr || np != nt)
        goto out;
    /* parametric coordinate by node index; NAN for nodes not on the curve */
    if (!(u_of = malloc(out->nnodes * sizeof *u_of)))
        goto out;
    for (size_t i = 0; i < out->nnodes; i++)
        u_of[i] = NAN;
    for (size_t i = 0; i < nt; i++)
        if (tags[i] < map->ntags && map->index[tags[i]] != UINT32_MAX)
            u_of[map->index[tags[i]]] = param[i];
    /* A closed curve (no end points, one, or both ends the same point) has its seam node at
     * one end of the range: an edge across the seam runs the short way round. */
    gmshModelGetParametrizationBounds(1, tag, &umin, &nmin, &umax, &nmax, &ierr);
    if (ierr || nmin != 1 || nmax != 1)
        goto out;
    gmshModelGetBoundary(dt, 2, &bnd, &nbnd, 0, 0, 0, &ierr);
    if (!ierr && (nbnd <= 2 || (nbnd == 4 && bnd[1] == bnd[3])))
        period = umax[0] - umin[0];
    if (!(u = malloc((out->nothers - first) * (SPAN_SAMPLES + 1) * sizeof *u)))
        goto out;
    for (size_t k = first; k < out->nothers; k++) {
        const struct mesh_other *o = &out->others[k];
        double ua = u_of[out->other_nodes[o->first]], ub = u_of[out->other_nodes[o->first + 1]];
        if (o->dim != 1 || !isfinite(ua) || !isfinite(ub))
            continue;
        if (period > 0 && fabs(ub - ua) > 0.5 * period) {
            if (ub < ua)
                ub += period;
            else
                ua += period;
        }
        for (int j = 0; j <= SPAN_SAMPLES; j++) {
            double x = ua + (ub - ua) * j / SPAN_SAMPLES;
            u[nu++] = period > 0 && x > umax[0] ? x - period : x;
        }
    }
    if (nu == 0)
        goto out;
    gmshModelGetDerivative(1, tag, u, nu, &d, &nd, &ierr);
    if (ierr || nd != 3 * nu)
        goto out;
    nu = 0;
    for (size_t k = first; k < out->nothers; k++) {
        struct mesh_other *o = &out->others[k];
        double ua = u_of[out->other_nodes[o->first]], ub = u_of[out->other_nodes[o->first + 1]];
        double span = 0;
        int ok = 1;
        if (o->dim != 1 || !isfinite(ua) || !isfinite(ub))
            continue;
        for (int j = 0; j < SPAN_SAMPLES; j++, nu++) {
            const double *a = d + 3 * nu, *b = d + 3 * (nu + 1);
            double c[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                           a[0] * b[1] - a[1] * b[0]};
            double dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
            double cl = sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
            if (cl == 0 && dot <= 0) /* a vanishing tangent: nothing to measure */
                ok = 0;
            span += atan2(cl, dot) * (180.0 / 3.14159265358979323846);
        }
        nu++; /* the edge's last sample */
        if (ok)
            o->span = span;
    }
out:
    gmshFree(tags);
    gmshFree(coord);
    gmshFree(param);
    gmshFree(umin);
    gmshFree(umax);
    gmshFree(bnd);
    gmshFree(d);
    free(u_of);
    free(u);
}

static int gmsh_convert(struct mesh *out, char *err, size_t errlen)
{
    int ierr = 0, rc = -1;
    size_t *ntags = NULL, nn = 0, nc = 0, np = 0;
    double *coord = NULL, *param = NULL;
    int *dimtags = NULL;
    size_t ndimtags = 0;
    struct node_map map = {NULL, 0};

    gmshModelMeshGetNodes(&ntags, &nn, &coord, &nc, &param, &np, -1, -1, 0, 0, &ierr);
    if (ierr || nc != 3 * nn) {
        gmsh_last_error(err, errlen, "cannot read the mesh nodes");
        goto out;
    }
    size_t maxtag = 0;
    for (size_t i = 0; i < nn; i++)
        if (ntags[i] > maxtag)
            maxtag = ntags[i];
    if (maxtag > 16 * nn + 1024) {
        snprintf(err, errlen, "node tags too sparse (largest %zu for %zu nodes)", maxtag, nn);
        goto out;
    }
    map.ntags = maxtag + 1;
    map.index = malloc(map.ntags * sizeof *map.index);
    if (!map.index)
        goto nomem;
    memset(map.index, 0xff, map.ntags * sizeof *map.index);
    for (size_t i = 0; i < nn; i++) {
        int64_t k = mesh_add_node(out, ntags[i], coord[3 * i], coord[3 * i + 1], coord[3 * i + 2]);
        if (k < 0)
            goto nomem;
        map.index[ntags[i]] = (uint32_t)k;
    }

    gmshModelGetEntities(&dimtags, &ndimtags, -1, &ierr);
    for (size_t e = 0; !ierr && e < ndimtags / 2; e++) {
        int dim = dimtags[2 * e], tag = dimtags[2 * e + 1];
        int *phys = NULL;
        size_t nphys = 0;
        gmshModelGetPhysicalGroupsForEntity(dim, tag, &phys, &nphys, &ierr);
        int add = mesh_add_entity(out, dim, tag, phys, nphys);
        gmshFree(phys);
        if (add)
            goto nomem;

        int *types = NULL;
        size_t first_other = out->nothers;
        size_t ntypes = 0, **etags = NULL, *etags_n = NULL, etags_nn = 0;
        size_t **enodes = NULL, *enodes_n = NULL, enodes_nn = 0;
        gmshModelMeshGetElements(&types, &ntypes, &etags, &etags_n, &etags_nn, &enodes,
                                 &enodes_n, &enodes_nn, dim, tag, &ierr);
        int bad = ierr != 0;
        for (size_t t = 0; !bad && t < ntypes; t++) {
            int nper = mesh_gmsh_type_nodes(types[t]);
            if (nper <= 0 || enodes_n[t] != etags_n[t] * (size_t)nper) {
                bad = 1;
                break;
            }
            for (size_t k = 0; !bad && k < etags_n[t]; k++) {
                uint32_t idx[64];
                for (int j = 0; j < nper && j < 64; j++) {
                    size_t nt = enodes[t][k * (size_t)nper + (size_t)j];
                    if (nt >= map.ntags || map.index[nt] == UINT32_MAX) {
                        bad = 1;
                        break;
                    }
                    idx[j] = map.index[nt];
                }
                if (bad || nper > 64)
                    break;
                int tdim = mesh_gmsh_type_dim(types[t]);
                int r = tdim == 2 && (types[t] == MESH_GMSH_TRI3 || types[t] == MESH_GMSH_QUAD4 ||
                                      types[t] == MESH_GMSH_TRI6 || types[t] == MESH_GMSH_QUAD8 ||
                                      types[t] == MESH_GMSH_QUAD9)
                            ? mesh_add_elem(out, types[t], etags[t][k], tag, idx)
                            : mesh_add_other(out, types[t], tdim, etags[t][k], tag, idx,
                                             (size_t)nper);
                if (r)
                    bad = 1;
            }
        }
        for (size_t t = 0; t < etags_nn; t++)
            gmshFree(etags[t]);
        for (size_t t = 0; t < enodes_nn; t++)
            gmshFree(enodes[t]);
        gmshFree(types);
        gmshFree(etags);
        gmshFree(etags_n);
        gmshFree(enodes);
        gmshFree(enodes_n);
        if (bad) {
            snprintf(err, errlen, "cannot convert the elements of entity (%d, %d)", dim, tag);
            goto out;
        }
        if (dim == 1)
            curve_spans(out, tag, first_other, &map);
    }

    int *groups = NULL;
    size_t ngroups = 0;
    gmshModelGetPhysicalGroups(&groups, &ngroups, -1, &ierr);
    for (size_t g = 0; !ierr && g < ngroups / 2; g++) {
        char *pname = NULL;
        gmshModelGetPhysicalName(groups[2 * g], groups[2 * g + 1], &pname, &ierr);
        int r = mesh_add_physical(out, groups[2 * g], groups[2 * g + 1], pname ? pname : "");
        gmshFree(pname);
        if (r) {
            gmshFree(groups);
            goto nomem;
        }
    }
    gmshFree(groups);
    rc = 0;
    goto out;
nomem:
    snprintf(err, errlen, "out of memory converting the mesh");
out:
    free(map.index);
    gmshFree(ntags);
    gmshFree(coord);
    gmshFree(param);
    gmshFree(dimtags);
    return rc;
}

/* Runs in the evaluation child (adapter.h): options changed here die with it, or are reset
 * before its next evaluation (gmsh_reuse_reset). */
static int gmsh_mesh(void *handle, json_t *params, struct mesh *out, char *err, size_t errlen)
{
    int ierr = 0;
    gmshModelSetCurrent(handle, &ierr);
    if (ierr) {
        snprintf(err, errlen, "geometry model %s is gone", (const char *)handle);
        return -1;
    }
    gmsh_fixed_options();
    for (size_t i = 0; i < GMSH_NPARAMS; i++) {
        const char *name = gmsh_space[i].name;
        gmshOptionSetNumber(name, json_number_value(json_object_get(params, name)), &ierr);
        if (ierr) {
            gmsh_last_error(err, errlen, name);
            return -1;
        }
    }
    gmshModelMeshGenerate(2, &ierr);
    if (ierr) {
        gmsh_last_error(err, errlen, "Gmsh failed to mesh");
        return -1;
    }
    return gmsh_convert(out, err, errlen);
}

/* Which requests an evaluation child may mesh after others (adapter.h: reusable): those a
 * child that meshed other requests of the set (its mesh cleared and its options reset,
 * gmsh_reuse_reset) was measured to mesh bit for bit as a fresh child does, over the bundled
 * parts, the test geometries and Gmsh's own demos and tutorials: the 2D algorithms
 * 1 MeshAdapt, 2 Automatic, 5 Delaunay and 6 Frontal-Delaunay, with any sizes, smoothing and
 * simple recombination (RecombinationAlgorithm 0 or 2). Not 7 (BAMG) nor 9 (packing of
 * parallelograms), which mesh differently once the process's heap has been used (addresses
 * order their containers), nor 8; nor the Blossom recombination (1, 3) when it runs, which
 * did on one of the demos (a thick solid's faces, with every one of the four algorithms): only
 * with RecombineAll off on a geometry whose surfaces were seen not to recombine by themselves
 * (a fresh child meshed it without quadrangles, GMSH_FACT_PLAIN). */
#define GMSH_FACT_PLAIN 1      /* RecombineAll off gave no quadrangle */
#define GMSH_FACT_RECOMBINES 2 /* RecombineAll off gave quadrangles: a .geo recombines */

static int gmsh_reusable(const json_t *params, unsigned facts)
{
    double a = json_number_value(json_object_get(params, "Mesh.Algorithm"));
    double ra = json_number_value(json_object_get(params, "Mesh.RecombinationAlgorithm"));
    int all = json_number_value(json_object_get(params, "Mesh.RecombineAll")) != 0;
    if (a != 1 && a != 2 && a != 5 && a != 6)
        return 0;
    if (ra == 0 || ra == 2)
        return 1;
    return !all && (facts & GMSH_FACT_PLAIN) && !(facts & GMSH_FACT_RECOMBINES);
}

static unsigned gmsh_reuse_learn(const json_t *params, const json_t *answer, unsigned facts)
{
    if (json_number_value(json_object_get(params, "Mesh.RecombineAll")) != 0)
        return facts;
    json_t *quads = json_object_get(json_object_get(answer, "stats"), "quads");
    if (!json_is_integer(quads))
        return facts;
    return facts | (json_integer_value(quads) ? GMSH_FACT_RECOMBINES : GMSH_FACT_PLAIN);
}

static int gmsh_reuse_reset(void *handle)
{
    int ierr = 0;
    char err[256];
    if (loaded_with_mesh)
        return -1;
    gmshModelSetCurrent(handle, &ierr);
    if (ierr)
        return -1;
    gmshModelMeshClear(NULL, 0, &ierr);
    if (ierr)
        return -1;
    return gmsh_reset_options(err, sizeof err);
}

/* Entity counts, physical groups and the bounding box of the loaded model (adapter.h). */
static int gmsh_inspect(void *handle, json_t *out, char *err, size_t errlen)
{
    static const char *const counts[] = {"points", "curves", "surfaces", "volumes"};
    int ierr = 0, *dimtags = NULL;
    size_t n = 0;
    gmshModelSetCurrent(handle, &ierr);
    for (int dim = 0; dim <= 3 && !ierr; dim++) {
        gmshModelGetEntities(&dimtags, &n, dim, &ierr);
        gmshFree(dimtags);
        dimtags = NULL;
        /* n counts the numbers of the (dim, tag) pairs: two per entity */
        json_object_set_new(out, counts[dim], json_integer((json_int_t)(n / 2)));
    }
    double b[6] = {0, 0, 0, 0, 0, 0};
    if (!ierr)
        gmshModelGetBoundingBox(-1, -1, &b[0], &b[1], &b[2], &b[3], &b[4], &b[5], &ierr);
    json_t *groups = json_array();
    if (!ierr)
        gmshModelGetPhysicalGroups(&dimtags, &n, -1, &ierr);
    for (size_t i = 0; !ierr && groups && i + 1 < n; i += 2) {
        char *name = NULL;
        gmshModelGetPhysicalName(dimtags[i], dimtags[i + 1], &name, &ierr);
        json_array_append_new(groups, json_pack("{s:i, s:i, s:s}", "dim", dimtags[i], "tag",
                                                dimtags[i + 1], "name", name ? name : ""));
        gmshFree(name);
    }
    gmshFree(dimtags);
    if (ierr || !groups) {
        json_decref(groups);
        gmsh_last_error(err, errlen, "Gmsh cannot describe the geometry");
        return -1;
    }
    json_object_set_new(out, "physical_groups", groups);
    json_t *topology = gmsh_topology();
    if (topology)
        json_object_set_new(out, "topology", topology);
    json_object_set_new(out, "bbox", json_pack("[f, f, f, f, f, f]", b[0], b[1], b[2], b[3],
                                               b[4], b[5]));
    return 0;
}

/* The start designs a guided job tries first (adapter.h, "starts"), sizes relative to S: a
 * greedy portfolio over the project's eleven benchmark parts (bench/parts), each the best mesh
 * known on one of them (the rib's, the sector's, the L-bracket's, the channel's), chosen so
 * that the mean over the parts of each part's best ratio to its best mesh known is least
 * (bench/bench_optimizers.py; ga/README.md, "Start designs", says how it was measured). This
 * initializer is the one place they live. */
static const char gmsh_starts[] =
    "["
    "{\"Mesh.Algorithm\": 9, \"Mesh.RecombineAll\": 1, \"Mesh.RecombinationAlgorithm\": 3,"
    " \"Mesh.MeshSizeMax\": {\"relative\": 1.324}, \"Mesh.MeshSizeFactor\": 0.5,"
    " \"Mesh.MeshSizeFromCurvature\": 5, \"Mesh.Smoothing\": 6},"
    "{\"Mesh.Algorithm\": 9, \"Mesh.RecombineAll\": 1, \"Mesh.RecombinationAlgorithm\": 1,"
    " \"Mesh.MeshSizeMax\": {\"relative\": 0.69}, \"Mesh.MeshSizeFactor\": 1.172,"
    " \"Mesh.MeshSizeFromCurvature\": 3, \"Mesh.Smoothing\": 3},"
    "{\"Mesh.Algorithm\": 9, \"Mesh.RecombineAll\": 1, \"Mesh.RecombinationAlgorithm\": 2,"
    " \"Mesh.MeshSizeMax\": {\"relative\": 1.288}, \"Mesh.MeshSizeFactor\": 0.576,"
    " \"Mesh.MeshSizeFromCurvature\": 0, \"Mesh.Smoothing\": 9},"
    "{\"Mesh.Algorithm\": 9, \"Mesh.RecombineAll\": 1, \"Mesh.RecombinationAlgorithm\": 1,"
    " \"Mesh.MeshSizeMax\": {\"relative\": 0.671}, \"Mesh.MeshSizeFactor\": 0.94,"
    " \"Mesh.MeshSizeFromCurvature\": 8, \"Mesh.Smoothing\": 1}"
    "]";

const struct adapter_ops adapter_ops = {
    .name = "gmsh",
    .version = gmsh_version,
    .space = gmsh_params,
    .load = gmsh_load,
    .unload = gmsh_unload,
    .mesh = gmsh_mesh,
    .init = gmsh_init,
    .formats = gmsh_formats,
    .script_check = gmsh_script_check,
    .inspect = gmsh_inspect,
    .restrict_area = gmsh_restrict_area,
    .reusable = gmsh_reusable,
    .reuse_learn = gmsh_reuse_learn,
    .reuse_reset = gmsh_reuse_reset,
    /* The roles of the paper's SmartSize controls (section 3): ESIZE as the largest element
     * size relative to the job's target size S (67-150%), FAC, ANGL as elements per 2*pi of
     * curvature; plus the choices Gmsh offers for quads. Ranges are the useful part of each
     * option's domain: a size factor of 0.05 makes meshes 400 times larger, not better. The
     * paper's ANGL of 20-50 degrees per element is 7-18 elements per 2*pi (0 turns it off);
     * from about 14 Gmsh 4.8.4 can spend minutes on a spline, so the range stops at 12.
     * BAMG (7) stays in the space but not in the search: ten times slower than the others on
     * our test areas and never the best. */
    .recommended = "["
                   "{\"name\": \"Mesh.MeshSizeMax\", \"relative\": true, \"min\": 0.67, \"max\": 1.5},"
                   "{\"name\": \"Mesh.MeshSizeFactor\", \"min\": 0.5, \"max\": 2.0},"
                   "{\"name\": \"Mesh.MeshSizeFromCurvature\", \"min\": 0, \"max\": 12},"
                   "{\"name\": \"Mesh.Algorithm\", \"values\": [1, 2, 5, 6, 9]},"
                   "{\"name\": \"Mesh.RecombineAll\"},"
                   "{\"name\": \"Mesh.RecombinationAlgorithm\"},"
                   "{\"name\": \"Mesh.Smoothing\", \"min\": 0, \"max\": 10}"
                   "]",
    .starts = gmsh_starts,
};
