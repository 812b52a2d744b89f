/* test_regions.c: mesh/regions.c on hand-built meshes with known layer counts, row structure
 * and pattern counts (thickness across a strip, the paper's Fig. 2 collapse from three layers
 * to one, eq. (5) over one surface, eq. (4) with and without its penalty). */
#include <criterion/criterion.h>
#include <math.h>
#include <string.h>

#include "../mesh/mesh.h"
#include "../mesh/metric.h"
#include "../mesh/regions.h"

/* ---- building meshes by coordinates: nodes are shared by position ---- */

static uint32_t node_at(struct mesh *m, double x, double y)
{
    for (size_t i = 0; i < m->nnodes; i++) {
        const double *p = mesh_node_xyz(m, (uint32_t)i);
        if (fabs(p[0] - x) < 1e-9 && fabs(p[1] - y) < 1e-9)
            return (uint32_t)i;
    }
    int64_t k = mesh_add_node(m, m->nnodes + 1, x, y, 0);
    cr_assert_geq(k, 0);
    return (uint32_t)k;
}

/* Counter-clockwise corners (x0, y0, x1, y1, ...). */
static void quad(struct mesh *m, int32_t surface, const double c[8])
{
    uint32_t n[4];
    for (int i = 0; i < 4; i++)
        n[i] = node_at(m, c[2 * i], c[2 * i + 1]);
    cr_assert_eq(mesh_add_elem(m, MESH_GMSH_QUAD4, m->nelems + 1, surface, n), 0);
}

static void tri(struct mesh *m, int32_t surface, const double c[6])
{
    uint32_t n[3];
    for (int i = 0; i < 3; i++)
        n[i] = node_at(m, c[2 * i], c[2 * i + 1]);
    cr_assert_eq(mesh_add_elem(m, MESH_GMSH_TRI3, m->nelems + 1, surface, n), 0);
}

/* Line elements on curve entity `curve` from (x0, y0) to (x1, y1) in `n` equal pieces. */
static void line(struct mesh *m, int32_t curve, double x0, double y0, double x1, double y1,
                 int n)
{
    for (int i = 0; i < n; i++) {
        uint32_t e[2] = {node_at(m, x0 + (x1 - x0) * i / n, y0 + (y1 - y0) * i / n),
                         node_at(m, x0 + (x1 - x0) * (i + 1) / n, y0 + (y1 - y0) * (i + 1) / n)};
        cr_assert_eq(mesh_add_other(m, 1, 1, m->nothers + 1, curve, e, 2), 0);
    }
}

/* Entity (dim, tag) in physical group `ptag` named `name`. */
static void group(struct mesh *m, int dim, int32_t tag, int ptag, const char *name)
{
    cr_assert_eq(mesh_add_entity(m, dim, tag, &ptag, 1), 0);
    cr_assert_eq(mesh_add_physical(m, dim, ptag, name), 0);
}

/* Structured quads on [x0, x1] x [y0, y1], nx by ny, on surface `surface`. Cells listed in
 * `split` (index iy * nx + ix, -1 terminated) become two triangles instead. */
static void block(struct mesh *m, int32_t surface, double x0, double y0, double x1, double y1,
                  int nx, int ny, const int *split)
{
    double hx = (x1 - x0) / nx, hy = (y1 - y0) / ny;
    for (int iy = 0; iy < ny; iy++)
        for (int ix = 0; ix < nx; ix++) {
            double a = x0 + ix * hx, b = y0 + iy * hy;
            int s = 0;
            for (const int *p = split; p && *p >= 0; p++)
                s |= *p == iy * nx + ix;
            if (s) {
                tri(m, surface, (double[]){a, b, a + hx, b, a + hx, b + hy});
                tri(m, surface, (double[]){a, b, a + hx, b + hy, a, b + hy});
            } else {
                quad(m, surface, (double[]){a, b, a + hx, b, a + hx, b + hy, a, b + hy});
            }
        }
}

static struct region_def thickness(int layers)
{
    struct region_def d;
    memset(&d, 0, sizeof d);
    d.kind = REGION_THICKNESS;
    d.weight = 1;
    strcpy(d.between[0], "blade_left");
    strcpy(d.between[1], "blade_right");
    d.layers = layers;
    return d;
}

/* A strip 6 long, `k` layers thick, between curve 1 (y = 0, "blade_left") and curve 2 (top,
 * "blade_right"). */
static void strip(struct mesh *m, int k, const int *split)
{
    mesh_init(m);
    block(m, 1, 0, 0, 6, k, 6, k, split);
    line(m, 1, 0, 0, 6, 0, 6);
    line(m, 2, 0, k, 6, k, 6);
    group(m, 2, 1, 10, "strip");
    group(m, 1, 1, 1, "blade_left");
    group(m, 1, 2, 2, "blade_right");
}

static struct region_stats measure1(const struct mesh *m, struct region_def d)
{
    struct region_stats st;
    char err[256] = "";
    cr_assert_eq(regions_measure(m, &d, 1, &st, err, sizeof err), 0, "%s", err);
    return st;
}

Test(regions, structured_strip_has_its_layer_count_everywhere)
{
    struct mesh m;
    strip(&m, 3, NULL);
    struct region_def d = thickness(3);
    struct region_stats st = measure1(&m, d);
    cr_expect_eq(st.edges, 12, "six edges on each curve: %zu", st.edges);
    cr_expect_eq(st.mismatched, 0);
    cr_expect_float_eq(st.length, 12.0, 1e-12);
    cr_expect_float_eq(region_value(&d, &st), 0.0, 1e-12);
    /* The same strip against another target: every walk mismatches. */
    for (int k = 1; k <= 5; k += 1) {
        if (k == 3)
            continue;
        d = thickness(k);
        st = measure1(&m, d);
        cr_expect_eq(st.mismatched, 12, "k = %d: %zu", k, st.mismatched);
        cr_expect_float_eq(region_value(&d, &st), 1.0, 1e-12);
    }
    mesh_free(&m);
}

Test(regions, a_triangle_in_the_way_is_a_mismatch)
{
    struct mesh m;
    /* The middle cell of column 2 is two triangles: that column has no layer count. */
    strip(&m, 3, (int[]){1 * 6 + 2, -1});
    struct region_def d = thickness(3);
    struct region_stats st = measure1(&m, d);
    cr_expect_eq(st.mismatched, 2, "one edge of each curve: %zu", st.mismatched);
    cr_expect_float_eq(region_value(&d, &st), 2.0 / 12.0, 1e-12);
    mesh_free(&m);
}

/* The paper's Fig. 2: three layers at one end, quickly one. Columns x in [0, 2] are three
 * layers; x in [2, 3] a transition (two quads, two triangles around a node at (2.5, 0.5));
 * x in [3, 5] one layer. Each curve has five unit edges. */
static void collapse(struct mesh *m)
{
    const double t = 1.0 / 3, u = 2.0 / 3;
    mesh_init(m);
    block(m, 1, 0, 0, 2, 1, 2, 3, NULL);
    quad(m, 1, (double[]){2, 0, 3, 0, 2.5, 0.5, 2, t});
    tri(m, 1, (double[]){3, 0, 3, 1, 2.5, 0.5});
    quad(m, 1, (double[]){2, t, 2.5, 0.5, 3, 1, 2, u});
    tri(m, 1, (double[]){2, u, 3, 1, 2, 1});
    block(m, 1, 3, 0, 5, 1, 2, 1, NULL);
    line(m, 1, 0, 0, 5, 0, 5);
    line(m, 2, 0, 1, 5, 1, 5);
    group(m, 2, 1, 10, "strip");
    group(m, 1, 1, 1, "blade_left");
    group(m, 1, 2, 2, "blade_right");
}

Test(regions, collapse_from_three_layers_to_one)
{
    struct mesh m;
    collapse(&m);
    cr_assert_eq(m.nelems, 6 + 4 + 2);
    /* k = 3: the two left edges of each curve match; the transition and the two one-layer
     * edges do not. */
    struct region_def d = thickness(3);
    struct region_stats st = measure1(&m, d);
    cr_expect_eq(st.edges, 10);
    cr_expect_eq(st.mismatched, 6, "%zu", st.mismatched);
    cr_expect_float_eq(region_value(&d, &st), 0.6, 1e-12);
    /* k = 1: now the right end matches and the left end does not. */
    d = thickness(1);
    st = measure1(&m, d);
    cr_expect_eq(st.mismatched, 6, "%zu", st.mismatched);
    /* Through metric_score with a weight: adds weight * share to the total. */
    struct metric_settings s;
    struct metric_stats ms;
    struct metric_score sc, sc0;
    cr_assert_eq(metric_measure(&m, 0, &ms), 0);
    metric_settings_default(&s);
    metric_score(&ms, &s, &sc0);
    s.nregions = 1;
    s.regions[0] = thickness(3);
    s.regions[0].weight = 2;
    ms.nregions = 1;
    ms.regions[0] = measure1(&m, s.regions[0]);
    metric_score(&ms, &s, &sc);
    cr_expect_float_eq(sc.regions[0], 0.6, 1e-12);
    cr_expect_float_eq(sc.total, sc0.total + 1.2, 1e-9);
    /* Statistics without the region (measured before it was configured) add nothing. */
    ms.nregions = 0;
    metric_score(&ms, &s, &sc);
    cr_expect(isnan(sc.regions[0]));
    cr_expect_float_eq(sc.total, sc0.total, 1e-12);
    mesh_free(&m);
}

Test(regions, unknown_names_are_refused_with_the_field)
{
    struct mesh m;
    struct region_stats st;
    char err[256] = "";
    strip(&m, 2, NULL);
    struct region_def d = thickness(2);
    strcpy(d.between[1], "nowhere");
    cr_expect_eq(regions_measure(&m, &d, 1, &st, err, sizeof err), MESH_EINVAL);
    cr_expect(strstr(err, "regions[0].between[1]") && strstr(err, "nowhere"), "%s", err);
    memset(&d, 0, sizeof d);
    d.kind = REGION_PATTERN;
    strcpy(d.region, "blade_left"); /* a curve, not a surface */
    cr_expect_eq(regions_measure(&m, &d, 1, &st, err, sizeof err), MESH_EINVAL);
    cr_expect(strstr(err, "regions[0].region: no physical surface"), "%s", err);
    mesh_free(&m);
}

/* Two surfaces: "left" a 2 x 2 quad grid on [0, 2]^2, "right" triangles on [2, 3] x [0, 2]. */
Test(regions, pattern_counts_only_the_named_surface)
{
    struct mesh m, alone;
    mesh_init(&m);
    block(&m, 1, 0, 0, 2, 2, 2, 2, NULL);
    block(&m, 2, 2, 0, 3, 2, 1, 2, (int[]){0, 1, -1});
    group(&m, 2, 1, 1, "left");
    group(&m, 2, 2, 2, "right");
    struct region_def d;
    memset(&d, 0, sizeof d);
    d.kind = REGION_PATTERN;
    d.weight = 1;
    strcpy(d.region, "left");
    struct region_stats st = measure1(&m, d);
    /* 9 nodes; the centre is interior with four elements; the four edge midpoints (the one on
     * the interface with "right" included) are boundary nodes with two: 1 - 5/9. */
    cr_expect_eq(st.nodes, 9);
    cr_expect_eq(st.interior4, 1);
    cr_expect_eq(st.boundary2, 4);
    cr_expect_float_eq(region_value(&d, &st), 4.0 / 9.0, 1e-12);
    /* The same counts as the whole-mesh metric on the surface alone. */
    struct metric_stats ms;
    mesh_init(&alone);
    block(&alone, 1, 0, 0, 2, 2, 2, 2, NULL);
    cr_assert_eq(metric_measure(&alone, 0, &ms), 0);
    cr_expect_eq(ms.nodes, st.nodes);
    cr_expect_eq(ms.interior4, st.interior4);
    cr_expect_eq(ms.boundary2, st.boundary2);
    /* The triangles (diagonals from (2, 0) and (2, 1)): every node is on the boundary; those
     * with two elements are (2, 0) and (3, 2): E = 2. */
    strcpy(d.region, "right");
    st = measure1(&m, d);
    cr_expect_eq(st.nodes, 6);
    cr_expect_eq(st.interior4, 0);
    cr_expect_eq(st.boundary2, 2);
    mesh_free(&alone);
    mesh_free(&m);
}

/* The fillet area: a blade (surface 2, "blade") 3 wide and 4 tall on [0, 3] x [2, 6], its rows
 * starting at the top curve "blade_top"; below it the fillet (surface 1, "fillet") on
 * [-2, 5] x [0, 2], 7 x 2 quads, with short lateral curves "side_left" (x = -2) and
 * "side_right" (x = 5). Both surfaces are in "area". `blade_split`: blade cells made
 * triangles. */
static void fillet_area(struct mesh *m, const int *blade_split, const int *fillet_split)
{
    mesh_init(m);
    block(m, 1, -2, 0, 5, 2, 7, 2, fillet_split);
    block(m, 2, 0, 2, 3, 6, 3, 4, blade_split);
    line(m, 1, 0, 6, 3, 6, 3);
    line(m, 2, -2, 0, -2, 2, 2);
    line(m, 3, 5, 0, 5, 2, 2);
    int both[2] = {10, 20};
    cr_assert_eq(mesh_add_entity(m, 2, 1, both, 2), 0);
    int blade[2] = {11, 20};
    cr_assert_eq(mesh_add_entity(m, 2, 2, blade, 2), 0);
    cr_assert_eq(mesh_add_physical(m, 2, 10, "fillet"), 0);
    cr_assert_eq(mesh_add_physical(m, 2, 11, "blade"), 0);
    cr_assert_eq(mesh_add_physical(m, 2, 20, "area"), 0);
    group(m, 1, 1, 1, "blade_top");
    group(m, 1, 2, 2, "side_left");
    group(m, 1, 3, 3, "side_right");
}

static struct region_def fillet_def(void)
{
    struct region_def d;
    memset(&d, 0, sizeof d);
    d.kind = REGION_FILLET_PATTERN;
    d.weight = 1;
    strcpy(d.region, "area");
    strcpy(d.blade, "blade");
    strcpy(d.blade_start, "blade_top");
    strcpy(d.lateral[0], "side_left");
    strcpy(d.lateral[1], "side_right");
    d.nlateral = 2;
    return d;
}

Test(regions, fillet_pattern_ideal_mesh_scores_zero)
{
    struct mesh m;
    fillet_area(&m, NULL, NULL);
    struct region_def d = fillet_def();
    struct region_stats st = measure1(&m, d);
    cr_expect_eq(st.blade_elements, 12);
    cr_expect_eq(st.e1, 12, "every blade quad is in a row from the top: %zu", st.e1);
    cr_expect_float_eq(st.e1_area, 12.0, 1e-12);
    cr_expect_eq(st.e2, 14);
    cr_expect_eq(st.e3, 14, "every fillet quad is in a row from a side: %zu", st.e3);
    cr_expect_float_eq(region_value(&d, &st), 0.0, 1e-12);
    mesh_free(&m);
}

Test(regions, fillet_pattern_penalty_when_blade_rows_stop_early)
{
    struct mesh m;
    /* The blade's second row from the top (y in [4, 5], cells 6..8) is triangles: the rows from
     * the top cover 3 of the blade's area 12 (< 75%), P = 2. E2 = 14 fillet quads + 6 blade
     * quads + 6 triangles = 26; E3 = the 14 fillet quads. */
    fillet_area(&m, (int[]){6, 7, 8, -1}, NULL);
    struct region_def d = fillet_def();
    struct region_stats st = measure1(&m, d);
    cr_expect_eq(st.e1, 3);
    cr_expect_float_eq(st.e1_area, 3.0, 1e-12);
    cr_expect_float_eq(st.blade_area, 12.0, 1e-12);
    cr_expect_eq(st.e2, 26, "%zu", st.e2);
    cr_expect_eq(st.e3, 14, "%zu", st.e3);
    cr_expect_float_eq(region_value(&d, &st), (1.0 - 14.0 / 26.0) + 2.0, 1e-12);
    mesh_free(&m);

    /* The lowest blade row (y in [2, 3], cells 0..2) triangles: rows reach 9 of 12 = 75%, no
     * penalty; E2 = 14 + 6 triangles, E3 = 14. */
    fillet_area(&m, (int[]){0, 1, 2, -1}, NULL);
    st = measure1(&m, d);
    cr_expect_eq(st.e1, 9);
    cr_expect_float_eq(region_value(&d, &st), 1.0 - 14.0 / 20.0, 1e-12);
    mesh_free(&m);

    /* A triangle pair in the fillet's lower row at x in [1, 2] (cell 3) cuts that row in two:
     * the rows from both sides still reach all the other quads, E3 = 13 of E2 = 15. */
    fillet_area(&m, NULL, (int[]){3, -1});
    st = measure1(&m, d);
    cr_expect_eq(st.e2, 15);
    cr_expect_eq(st.e3, 13);
    mesh_free(&m);
}
