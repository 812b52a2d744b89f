/* test_worker_gmsh_area.c: the "area" of a mesh request (adapters/PROTOCOL.md, "mesh") through
 * the real meshtune-worker-gmsh: one surface of the fan blade skin meshed alone, its boundary
 * curves divided exactly as asked, the same nodes on a curve two areas share, and the
 * refusals. */
#include <criterion/criterion.h>
#include <math.h>

#include "../mesh/mesh_merge.h"
#include "../mesh/msh.h"
#include "worker_client.h"

static struct worker_client wc;

static void start_worker(void)
{
    cr_assert_eq(worker_client_start_binary(&wc, "meshtune-worker-gmsh", NULL, NULL), 0);
}

static void stop_worker(void)
{
    int status = worker_client_stop(&wc);
    cr_expect(WIFEXITED(status) && WEXITSTATUS(status) == 0, "worker exit status %d", status);
}

TestSuite(worker_gmsh_area, .init = start_worker, .fini = stop_worker, .timeout = 120);

/* Surface 73 (wall1_0, 0.25 x 5) is bounded by curves 5 and 7 (spanwise, shared with surfaces
 * 71 and 75) and 44 and 31 (chordwise); surface 71 (cavity1_0) by 3, 43, 5, 30. */
static json_t *area_mesh(int surface, const char *curves_json, const char *out, const char *params)
{
    json_t *req = json_pack("{s:s, s:i, s:{s:s}, s:o, s:{s:f}, s:{s:i, s:o}}", "op", "mesh",
                            "id", 1, "geometry", "path", "data/fanblade.geo", "params",
                            json_loads(params ? params : "{\"Mesh.RecombineAll\": true}", 0, NULL),
                            "metric", "size", 0.3, "area", "surface", surface, "curves",
                            json_loads(curves_json, 0, NULL));
    if (out)
        json_object_set_new(req, "output", json_pack("{s:s}", "path", out));
    json_t *a = worker_client_call(&wc, req);
    json_decref(req);
    cr_assert(a, "no answer from the worker");
    return a;
}

static void read_mesh(const char *path, struct mesh *m)
{
    char err[512];
    mesh_init(m);
    cr_assert_eq(msh_read_file(path, m, err, sizeof err), 0, "%s", err);
}

/* The nodes of the line elements of curve `tag`, as coordinates (3 per node, distinct). */
static size_t curve_nodes(const struct mesh *m, int tag, double *xyz, size_t cap)
{
    size_t n = 0;
    for (size_t i = 0; i < m->nothers; i++) {
        const struct mesh_other *o = &m->others[i];
        if (o->dim != 1 || o->entity != tag)
            continue;
        for (size_t k = 0; k < o->nnodes; k++) {
            const double *p = mesh_node_xyz(m, m->other_nodes[o->first + k]);
            size_t j;
            for (j = 0; j < n; j++)
                if (!memcmp(&xyz[3 * j], p, 3 * sizeof *p))
                    break;
            if (j == n && n < cap)
                memcpy(&xyz[3 * n++], p, 3 * sizeof *p);
        }
    }
    return n;
}

Test(worker_gmsh_area, one_surface_alone_with_its_curves_divided_as_asked)
{
    char path[] = "/tmp/meshtune-test-area-XXXXXX.msh";
    cr_assert_eq(worker_client_temp_file(path, 4), 0, "%s", strerror(errno));
    json_t *a = area_mesh(73, "[[5, 18], [7, 18], [44, 2], [31, 2]]", path, NULL);
    cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
    struct mesh m;
    read_mesh(path, &m);
    /* only surface 73's elements: one row of 17 quads between the two 18-node curves */
    for (size_t i = 0; i < m.nelems; i++)
        cr_assert_eq(m.elems[i].entity, 73);
    cr_expect_eq(m.nelems, 17);
    cr_expect_eq(json_integer_value(json_object_get(json_object_get(a, "stats"), "triangles")), 0);
    double xyz[3 * 64];
    cr_expect_eq(curve_nodes(&m, 5, xyz, 64), 18);
    cr_expect_eq(curve_nodes(&m, 44, xyz, 64), 2);
    /* no curve of another surface is meshed */
    for (size_t i = 0; i < m.nothers; i++)
        if (m.others[i].dim == 1)
            cr_assert(m.others[i].entity == 5 || m.others[i].entity == 7 ||
                      m.others[i].entity == 44 || m.others[i].entity == 31,
                      "curve %d", (int)m.others[i].entity);
    mesh_free(&m);
    unlink(path);
    json_decref(a);
}

Test(worker_gmsh_area, two_areas_put_the_same_nodes_on_the_curve_they_share)
{
    char p1[] = "/tmp/meshtune-test-area-XXXXXX.msh", p2[] = "/tmp/meshtune-test-area-XXXXXX.msh";
    cr_assert_eq(worker_client_temp_file(p1, 4), 0, "%s", strerror(errno));
    cr_assert_eq(worker_client_temp_file(p2, 4), 0, "%s", strerror(errno));
    /* different parameters on each side: the shared curve 5 still gets the same nodes */
    json_t *a = area_mesh(73, "[[5, 18], [7, 18], [44, 2], [31, 2]]", p1,
                          "{\"Mesh.Algorithm\": 5, \"Mesh.Smoothing\": 0}");
    json_t *b = area_mesh(71, "[[3, 18], [5, 18], [43, 4], [30, 4]]", p2,
                          "{\"Mesh.Algorithm\": 6, \"Mesh.RecombineAll\": true, "
                          "\"Mesh.Smoothing\": 8}");
    cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
    cr_assert_str_eq(answer_status(b), "ok", "%s", answer_reason(b));
    struct mesh ma, mb;
    read_mesh(p1, &ma);
    read_mesh(p2, &mb);
    double xa[3 * 64], xb[3 * 64];
    size_t na = curve_nodes(&ma, 5, xa, 64), nb = curve_nodes(&mb, 5, xb, 64);
    cr_assert_eq(na, 18);
    cr_assert_eq(nb, 18);
    for (size_t i = 0; i < na; i++) {
        double best = INFINITY;
        for (size_t j = 0; j < nb; j++) {
            double d = fabs(xa[3 * i] - xb[3 * j]) + fabs(xa[3 * i + 1] - xb[3 * j + 1]) +
                       fabs(xa[3 * i + 2] - xb[3 * j + 2]);
            best = d < best ? d : best;
        }
        cr_expect_lt(best, 1e-12, "node %zu of curve 5 is %g from the other area's", i, best);
    }
    mesh_free(&ma);
    mesh_free(&mb);
    unlink(p1);
    unlink(p2);
    json_decref(a);
    json_decref(b);
}

Test(worker_gmsh_area, refusals_name_what_is_wrong)
{
    json_t *a = area_mesh(9999, "[]", NULL, NULL);
    cr_assert_str_eq(answer_status(a), "failed");
    cr_expect(strstr(answer_reason(a), "no surface 9999"), "%s", answer_reason(a));
    json_decref(a);
    json_t *req = json_pack("{s:s, s:i, s:{s:s}, s:{}, s:i}", "op", "mesh", "id", 2, "geometry",
                            "path", "data/fanblade.geo", "params", "area", 7);
    a = worker_client_call(&wc, req);
    cr_assert_str_eq(answer_status(a), "failed");
    cr_expect(strstr(answer_reason(a), "area: expected"), "%s", answer_reason(a));
    json_decref(a);
    json_decref(req);
}

/* The worker's answer to `req` (stolen), asserted ok. */
static json_t *call_ok(json_t *req)
{
    json_t *a = worker_client_call(&wc, req);
    json_decref(req);
    cr_assert(a, "no answer from the worker");
    cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
    return a;
}

/* Curves of "free" are the area's own: divided by the size its parameters give it (here
 * Mesh.MeshSizeMax = S / 2: about twice the plan's edges), with "even" in steps of two edges
 * from the listed count; the other curves stay as listed. */
/* wall1_0 (surface 73) meshed into `path` (read into *m) at Mesh.MeshSizeMax `max`, its curves
 * `free_json` its own choice (with `even`, and `classes_json` when not NULL): the answer, ok. */
static json_t *wall_free_mesh(double max, const char *free_json, int even,
                              const char *classes_json, const char *path, struct mesh *m)
{
    json_t *req = json_pack(
        "{s:s, s:i, s:{s:s}, s:{s:b, s:f}, s:{s:f}, s:{s:i, s:o, s:o, s:f, s:b}, s:{s:s}}",
        "op", "mesh", "id", 1, "geometry", "path", "data/fanblade.geo", "params",
        "Mesh.RecombineAll", 1, "Mesh.MeshSizeMax", max, "metric", "size", 0.3, "area",
        "surface", 73, "curves", json_loads("[[5, 18], [7, 18], [44, 2], [31, 2]]", 0, NULL),
        "free", json_loads(free_json, 0, NULL), "size", 0.3, "even", even, "output", "path",
        path);
    if (classes_json)
        json_object_set_new(json_object_get(req, "area"), "classes",
                            json_loads(classes_json, 0, NULL));
    json_t *a = call_ok(req);
    read_mesh(path, m);
    return a;
}

Test(worker_gmsh_area, free_curves_divided_by_the_areas_own_size)
{
    char path[] = "/tmp/meshtune-test-area-XXXXXX.msh";
    cr_assert_eq(worker_client_temp_file(path, 4), 0, "%s", strerror(errno));
    for (int even = 0; even <= 1; even++) {
        struct mesh m;
        json_t *a = wall_free_mesh(0.15, "[5]", even, NULL, path, &m);
        double xyz[3 * 128];
        size_t n5 = curve_nodes(&m, 5, xyz, 128), n7 = curve_nodes(&m, 7, xyz, 128);
        /* curve 5 is 17 edges of about 0.3: now about 34 of 0.15 */
        cr_expect(n5 >= 33 && n5 <= 37, "curve 5 has %zu nodes", n5);
        if (even)
            cr_expect_eq((n5 - 18) % 2, 0, "curve 5 has %zu nodes: parity changed", n5);
        cr_expect_eq(n7, 18);
        cr_expect_eq(curve_nodes(&m, 44, xyz, 128), 2);
        mesh_free(&m);
        json_decref(a);
    }
    unlink(path);
}

Test(worker_gmsh_area, a_class_of_curves_gets_one_count_from_its_longest)
{
    /* wall1_0's spanwise curves 5 and 7 (5.00 long) in one class with curve 2 (another area's,
     * 7.036, the longest): at h = 0.25 all get ceil(7.036 / 0.25) = 29 edges */
    char path[] = "/tmp/meshtune-test-area-XXXXXX.msh";
    cr_assert_eq(worker_client_temp_file(path, 4), 0, "%s", strerror(errno));
    struct mesh m;
    json_t *a = wall_free_mesh(0.25, "[5, 7]", 1, "[{\"curves\": [2, 5, 7], \"step\": 1}]", path,
                               &m);
    double xyz[3 * 128];
    cr_expect_eq(curve_nodes(&m, 5, xyz, 128), 30);
    cr_expect_eq(curve_nodes(&m, 7, xyz, 128), 30);
    cr_expect_eq(curve_nodes(&m, 44, xyz, 128), 2);
    mesh_free(&m);
    json_decref(a);
    unlink(path);
}

Test(worker_gmsh_area, the_topology_has_each_boundarys_turns)
{
    json_t *req = json_pack("{s:s, s:i, s:{s:s}}", "op", "inspect", "id", 2, "geometry", "path",
                            "data/fanblade.geo");
    json_t *a = worker_client_call(&wc, req);
    json_decref(req);
    cr_assert(a, "no answer from the worker");
    const json_t *turns = json_object_get(json_object_get(json_object_get(a, "geometry"),
                                                          "topology"), "turns"), *t;
    size_t i, k;
    cr_assert_eq(json_array_size(turns), 26);
    /* every area of the blade is a curved four-sided patch: four corners near 90 degrees */
    json_array_foreach(turns, i, t) {
        const json_t *deg = json_array_get(t, 1), *v;
        cr_assert_eq(json_array_size(deg), 4);
        json_array_foreach(deg, k, v)
            cr_expect(json_is_integer(v) && json_integer_value(v) > 80 &&
                      json_integer_value(v) < 100, "surface %lld",
                      (long long)json_integer_value(json_array_get(t, 0)));
    }
    json_decref(a);
}

/* Surface `surface` of `geo` meshed alone with `curves_json` and the sides `mapped_json` (NULL:
 * none) under `params`: its statistics (the answer's "stats", owned by *answer, which the
 * caller frees), the answer asserted ok. */
static const json_t *mapped_mesh(const char *geo, int surface, const char *curves_json,
                                 const char *mapped_json, const char *params, json_t **answer)
{
    json_t *req = json_pack("{s:s, s:i, s:{s:s}, s:o, s:{s:f}, s:{s:i, s:o}}", "op", "mesh",
                            "id", 1, "geometry", "path", geo, "params",
                            json_loads(params, 0, NULL), "metric", "size", 0.3, "area",
                            "surface", surface, "curves", json_loads(curves_json, 0, NULL));
    if (mapped_json)
        json_object_set_new(json_object_get(req, "area"), "mapped",
                            json_loads(mapped_json, 0, NULL));
    *answer = call_ok(req);
    return json_object_get(*answer, "stats");
}

static long stat_of(const json_t *st, const char *name)
{
    return (long)json_integer_value(json_object_get(st, name));
}

Test(worker_gmsh_area, matched_sides_are_meshed_as_a_structured_grid)
{
    /* cavity1_0 (surface 71: curves 3, 43, 5, 30 in loop order) with 17 x 4 edges: mapped on
     * its four sides, exactly 17 x 4 quadrangles on 18 x 5 nodes, whatever the 2D algorithm */
    const char *params = "{\"Mesh.RecombineAll\": true, \"Mesh.Algorithm\": 5}";
    const char *counts = "[[3, 18], [43, 5], [5, 18], [30, 5]]";
    json_t *a;
    const json_t *st = mapped_mesh("data/fanblade.geo", 71, counts, "[0, 1, 2, 3]", params, &a);
    cr_expect_eq(stat_of(st, "quads"), 68);
    cr_expect_eq(stat_of(st, "triangles"), 0);
    cr_expect_eq(stat_of(st, "nodes"), 90);
    cr_expect_eq(stat_of(st, "interior4"), 16 * 3);
    json_decref(a);
    st = mapped_mesh("data/fanblade.geo", 71, counts, NULL, params, &a);
    cr_expect_neq(stat_of(st, "interior4"), 16 * 3,
                  "the free mesher happens to make the grid: pick another area");
    json_decref(a);
    /* sides that do not match (4 edges against 6) keep the free mesher */
    st = mapped_mesh("data/fanblade.geo", 71, "[[3, 18], [43, 5], [5, 18], [30, 7]]",
                     "[0, 1, 2, 3]", params, &a);
    cr_expect_neq(stat_of(st, "nodes"), 90);
    json_decref(a);
}

Test(worker_gmsh_area, a_side_of_two_curves_is_mapped_on_its_four_corners)
{
    /* a 2 x 1 rectangle whose bottom is two curves (1, 2), then right 3, top 4, left 5: the
     * grid's corners are where the sides meet, not the point between curves 1 and 2 */
    char geo[] = "/tmp/meshtune-test-area-XXXXXX.geo";
    cr_assert_eq(worker_client_temp_file(geo, 4), 0, "%s", strerror(errno));
    FILE *f = fopen(geo, "w");
    cr_assert(f);
    fputs("Point(1) = {0, 0, 0}; Point(2) = {1, 0, 0}; Point(3) = {2, 0, 0};\n"
          "Point(4) = {2, 1, 0}; Point(5) = {0, 1, 0};\n"
          "Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 5};\n"
          "Line(5) = {5, 1}; Curve Loop(1) = {1, 2, 3, 4, 5}; Plane Surface(1) = {1};\n", f);
    cr_assert_eq(fclose(f), 0);
    const char *params = "{\"Mesh.RecombineAll\": true}";
    json_t *a;
    /* 4 x 2 cells on 5 x 3 nodes, the 3 inner nodes of valence 4 */
    const json_t *st = mapped_mesh(geo, 1, "[[1, 3], [2, 3], [3, 3], [4, 5], [5, 3]]",
                                   "[0, 0, 1, 2, 3]", params, &a);
    cr_expect_eq(stat_of(st, "quads"), 8);
    cr_expect_eq(stat_of(st, "triangles"), 0);
    cr_expect_eq(stat_of(st, "nodes"), 15);
    cr_expect_eq(stat_of(st, "interior4"), 3);
    json_decref(a);
    /* bottom 4 edges against top 6: not a grid, the free mesher's */
    st = mapped_mesh(geo, 1, "[[1, 3], [2, 3], [3, 3], [4, 7], [5, 3]]", "[0, 0, 1, 2, 3]",
                     params, &a);
    cr_expect_neq(stat_of(st, "nodes"), 15);
    json_decref(a);
    unlink(geo);
}

/* Node tags of element edge (a, b) in either direction, for counting. */
struct edge_count {
    size_t a, b, n;
};

static void count_edge(struct edge_count *e, size_t *ne, size_t a, size_t b)
{
    if (a > b) {
        size_t t = a;
        a = b;
        b = t;
    }
    for (size_t i = 0; i < *ne; i++)
        if (e[i].a == a && e[i].b == b) {
            e[i].n++;
            return;
        }
    e[(*ne)++] = (struct edge_count){a, b, 1};
}

Test(worker_gmsh_area, sides_two_edges_apart_are_a_structured_transition)
{
    /* cavity1_0 (surface 71: spanwise 3 and 5, chordwise 43 and 30) with 17 spanwise edges on
     * curve 3 and 19 on curve 5, 4 chordwise: a first column of 16 cells and one 1-to-3
     * template (4 quadrangles, 2 nodes of its own), then 3 columns of 19: 77 quadrangles on
     * 44 boundary and 3 x 18 + 2 interior nodes, every edge inside used twice, the
     * boundary's once, on its curves */
    char path[] = "/tmp/meshtune-test-area-XXXXXX.msh";
    cr_assert_eq(worker_client_temp_file(path, 4), 0, "%s", strerror(errno));
    const char *params = "{\"Mesh.RecombineAll\": true, \"Mesh.Algorithm\": 5}";
    const char *counts = "[[3, 18], [43, 5], [5, 20], [30, 5]]";
    json_t *req = json_pack("{s:s, s:i, s:{s:s}, s:o, s:{s:f}, s:{s:i, s:o, s:o, s:b}, "
                            "s:{s:s}}", "op", "mesh", "id", 1, "geometry", "path",
                            "data/fanblade.geo", "params", json_loads(params, 0, NULL),
                            "metric", "size", 0.3, "area", "surface", 71, "curves",
                            json_loads(counts, 0, NULL), "mapped",
                            json_loads("[0, 1, 2, 3]", 0, NULL), "transition", 1, "output",
                            "path", path);
    json_t *a = call_ok(req);
    const json_t *st = json_object_get(a, "stats");
    cr_expect_eq(stat_of(st, "quads"), 77);
    cr_expect_eq(stat_of(st, "triangles"), 0);
    cr_expect_eq(stat_of(st, "nodes"), 100);
    cr_expect_eq(stat_of(st, "inverted"), 0);
    struct mesh m;
    read_mesh(path, &m);
    struct mesh_conformity c;
    cr_assert_eq(mesh_conformity_check(&m, 1e-9, &c), 0);
    cr_expect_eq(c.duplicate_nodes, 0);
    cr_expect_eq(c.edges_over_two, 0);
    cr_expect_eq(c.open_off_curves, 0, "a gap inside the area: %zu of %zu open edges", c.open_off_curves, c.open_edges);
    cr_expect_eq(c.open_edges, 17 + 4 + 19 + 4);
    /* all on surface 71, and two nodes of valence 3 inside (the template's E and F) */
    struct edge_count *e = calloc(4 * m.nelems, sizeof *e);
    size_t ne = 0;
    cr_assert(e);
    for (size_t i = 0; i < m.nelems; i++) {
        cr_assert_eq(m.elems[i].entity, 71);
        cr_assert_eq(m.elems[i].shape, 4);
        for (int k = 0; k < 4; k++)
            count_edge(e, &ne, m.elems[i].node[k], m.elems[i].node[(k + 1) % 4]);
    }
    size_t inner = 0;
    for (size_t i = 0; i < ne; i++)
        inner += e[i].n == 2;
    cr_expect_eq(ne - inner, 44, "boundary edges");
    /* Euler for a disc: V - E + F = 1 */
    cr_expect_eq((long)m.nnodes - (long)ne + (long)m.nelems, 1);
    free(e);
    mesh_free(&m);
    unlink(path);
    json_decref(a);
    /* without area.transition the same sides keep the free mesher */
    st = mapped_mesh("data/fanblade.geo", 71, counts, "[0, 1, 2, 3]", params, &a);
    cr_expect_neq(stat_of(st, "nodes"), 100);
    json_decref(a);
}
