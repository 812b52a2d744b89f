/* test_metric_curves.c: mesh/metric_curves.c (feature resolution) on hand-computed curves:
 * circles of N edges, arcs of k edges, straight outlines with sharp corners, a fillet in one
 * edge, and the score term built from the counts. */
#include <criterion/criterion.h>
#include <math.h>
#include <string.h>

#include "../mesh/mesh.h"
#include "../mesh/metric.h"
#include "../mesh/metric_curves.h"

#define PI 3.14159265358979323846

static uint32_t node(struct mesh *m, double x, double y)
{
    int64_t i = mesh_add_node(m, m->nnodes + 1, x, y, 0);
    cr_assert(i >= 0);
    return (uint32_t)i;
}

static void line(struct mesh *m, int curve, uint32_t a, uint32_t b)
{
    uint32_t n[2] = {a, b};
    cr_assert_eq(mesh_add_other(m, 1, 1, m->nothers + 1, curve, n, 2), 0);
}

/* N equal edges round a circle of radius r, centred at (cx, cy), as one curve. */
static void circle(struct mesh *m, int curve, int n, double cx, double cy, double r)
{
    uint32_t first = (uint32_t)m->nnodes;
    for (int i = 0; i < n; i++)
        node(m, cx + r * cos(2 * PI * i / n), cy + r * sin(2 * PI * i / n));
    for (int i = 0; i < n; i++)
        line(m, curve, first + (uint32_t)i, first + (uint32_t)((i + 1) % n));
}

/* k equal edges on an arc of `deg` degrees from angle a0 (degrees) as one curve; returns the
 * index of its first node (its last is that + k). */
static uint32_t arc(struct mesh *m, int curve, int k, double cx, double cy, double r, double a0,
                    double deg)
{
    uint32_t first = (uint32_t)m->nnodes;
    for (int i = 0; i <= k; i++) {
        double t = (a0 + deg * i / k) * PI / 180;
        node(m, cx + r * cos(t), cy + r * sin(t));
    }
    for (int i = 0; i < k; i++)
        line(m, curve, first + (uint32_t)i, first + (uint32_t)i + 1);
    return first;
}

static struct metric_curve_stats measure(const struct mesh *m)
{
    struct metric_curve_stats cs;
    cr_assert_eq(metric_curves_measure(m, &cs), 0);
    return cs;
}

Test(metric_curves, circle_of_n_edges_spans_360_over_n)
{
    static const int ns[] = {3, 8, 15, 16, 17, 24, 100};
    for (size_t i = 0; i < sizeof ns / sizeof ns[0]; i++) {
        struct mesh m;
        mesh_init(&m);
        circle(&m, 7, ns[i], 0.3, -0.2, 0.12);
        struct metric_curve_stats cs = measure(&m);
        double span = 360.0 / ns[i];
        cr_expect_eq(cs.curves, 1, "N=%d", ns[i]);
        cr_expect_eq(cs.edges, (size_t)ns[i], "N=%d", ns[i]);
        cr_expect_eq(cs.exact, 0);
        cr_expect_float_eq(cs.span_max, span, 1e-9, "N=%d: span %.12g", ns[i], cs.span_max);
        cr_expect_eq(cs.hist[metric_span_bin(span)], (size_t)ns[i], "N=%d", ns[i]);
        /* 16 edges span exactly the default 22.5 degrees: not over it; 15 are */
        cr_expect_eq(metric_curves_over(&cs, 22.5), span > 22.5 + 1e-3 ? (size_t)ns[i] : 0,
                     "N=%d", ns[i]);
        mesh_free(&m);
    }
}

Test(metric_curves, arc_of_k_edges_spans_angle_over_k)
{
    /* a quarter arc in 3 edges: 30 degrees each, the end edges included (their outer end is a
     * vertex of the curve; the turn at their inner node is the chain's own) */
    struct mesh m;
    mesh_init(&m);
    arc(&m, 4, 3, 1.2, 0.7, 0.3, 180, 90);
    struct metric_curve_stats cs = measure(&m);
    cr_expect_eq(cs.curves, 1);
    cr_expect_eq(cs.edges, 3);
    cr_expect_float_eq(cs.span_max, 30.0, 1e-9);
    cr_expect_eq(cs.hist[metric_span_bin(30.0)], 3);
    cr_expect_eq(metric_curves_over(&cs, 22.5), 3);
    cr_expect_eq(metric_curves_over(&cs, 30.0), 0);
    mesh_free(&m);
}

Test(metric_curves, rectangle_has_no_curved_edges)
{
    /* sides in one edge each, and sides in three edges each: 90 degree corners between curves
     * are geometry, not unresolved curvature */
    for (int k = 1; k <= 3; k += 2) {
        struct mesh m;
        uint32_t c[4];
        mesh_init(&m);
        c[0] = node(&m, 0, 0);
        c[1] = node(&m, 2, 0);
        c[2] = node(&m, 2, 1);
        c[3] = node(&m, 0, 1);
        for (int s = 0; s < 4; s++) {
            const double *a = mesh_node_xyz(&m, c[s]), *b = mesh_node_xyz(&m, c[(s + 1) % 4]);
            uint32_t prev = c[s];
            double ax = a[0], ay = a[1], bx = b[0], by = b[1];
            for (int i = 1; i < k; i++) {
                uint32_t mid = node(&m, ax + (bx - ax) * i / k, ay + (by - ay) * i / k);
                line(&m, s + 1, prev, mid);
                prev = mid;
            }
            line(&m, s + 1, prev, c[(s + 1) % 4]);
        }
        struct metric_curve_stats cs = measure(&m);
        cr_expect_eq(cs.curves, 0, "k=%d", k);
        cr_expect_eq(cs.edges, 0, "k=%d", k);
        cr_expect_eq(cs.span_max, 0.0);
        mesh_free(&m);
    }
}

/* A platform (curve 1, two edges), a quarter fillet of radius 1 from (2, 0) to (3, 1) meshed by
 * its chord alone (curve 2), a wall (curve 3, two edges). */
static void fillet_in_one_edge(struct mesh *m)
{
    uint32_t p0 = node(m, 0, 0), p1 = node(m, 1, 0), p2 = node(m, 2, 0);
    uint32_t q0 = node(m, 3, 1), q1 = node(m, 3, 2), q2 = node(m, 3, 3);
    line(m, 1, p0, p1);
    line(m, 1, p1, p2);
    line(m, 2, p2, q0);
    line(m, 3, q0, q1);
    line(m, 3, q1, q2);
}

Test(metric_curves, fillet_in_one_edge_estimate_sees_a_straight_chord)
{
    /* The turns at the chord's ends (45 degrees each) are what a chamfer would show too: the
     * estimate counts nothing. */
    struct mesh m;
    mesh_init(&m);
    fillet_in_one_edge(&m);
    struct metric_curve_stats cs = measure(&m);
    cr_expect_eq(cs.curves, 0);
    cr_expect_eq(cs.edges, 0);
    mesh_free(&m);
}

Test(metric_curves, fillet_in_one_edge_exact_span_counts)
{
    struct mesh m;
    mesh_init(&m);
    fillet_in_one_edge(&m);
    m.others[2].span = 90.0; /* what the Gmsh adapter reads from the CAD curve */
    m.others[0].span = m.others[1].span = 0.0;
    struct metric_curve_stats cs = measure(&m);
    cr_expect_eq(cs.curves, 1);
    cr_expect_eq(cs.edges, 1);
    cr_expect_eq(cs.exact, 1);
    cr_expect_float_eq(cs.span_max, 90.0, 1e-12);
    cr_expect_eq(metric_curves_over(&cs, 22.5), 1);
    cr_expect_eq(metric_curves_over(&cs, 89.5), 1);
    cr_expect_eq(metric_curves_over(&cs, 90.0), 0);
    mesh_free(&m);
}

Test(metric_curves, sharp_corner_next_to_arc_is_not_counted)
{
    /* half disc: the diameter (curve 1, 4 edges) meets the semicircle (curve 2, 6 edges of 30
     * degrees) at 90 degree corners; the semicircle's end edges still read 30 */
    struct mesh m;
    mesh_init(&m);
    uint32_t a = arc(&m, 2, 6, 0, 0, 1, 0, 180);
    uint32_t left = a + 6, right = a, prev = left;
    for (int i = 1; i < 4; i++) {
        uint32_t mid = node(&m, -1 + 0.5 * i, 0);
        line(&m, 1, prev, mid);
        prev = mid;
    }
    line(&m, 1, prev, right);
    struct metric_curve_stats cs = measure(&m);
    cr_expect_eq(cs.curves, 1);
    cr_expect_eq(cs.edges, 6);
    cr_expect_float_eq(cs.span_max, 30.0, 1e-9);
    cr_expect_eq(cs.hist[metric_span_bin(30.0)], 6);
    mesh_free(&m);
}

Test(metric_curves, repeated_and_collapsed_line_elements)
{
    /* MSH 2.2 repeats an element once per physical group: the edge counts once. An element on
     * entity 0 (no curve) or joining a node to itself is left out. */
    struct mesh m;
    mesh_init(&m);
    circle(&m, 3, 8, 0, 0, 1);
    for (int i = 0; i < 8; i++)
        line(&m, 3, (uint32_t)((i + 1) % 8), (uint32_t)i);
    line(&m, 0, 0, 4);
    line(&m, 3, 2, 2);
    struct metric_curve_stats cs = measure(&m);
    cr_expect_eq(cs.curves, 1);
    cr_expect_eq(cs.edges, 8);
    cr_expect_float_eq(cs.span_max, 45.0, 1e-9);
    mesh_free(&m);
}

Test(metric_curves, gentle_curve_is_straight)
{
    /* an arc turning 0.9 degrees in 3 edges stays below METRIC_CURVED_DEG */
    struct mesh m;
    mesh_init(&m);
    arc(&m, 1, 3, 0, 0, 100, 0, 0.9);
    struct metric_curve_stats cs = measure(&m);
    cr_expect_eq(cs.curves, 0);
    mesh_free(&m);
}

Test(metric_curves, bins_and_limits)
{
    cr_expect_eq(metric_span_bin(0.0), 0);
    cr_expect_eq(metric_span_bin(0.5), 0);
    cr_expect_eq(metric_span_bin(0.51), 1);
    cr_expect_eq(metric_span_bin(22.5), 44);
    cr_expect_eq(metric_span_bin(22.50005), 44); /* rounding slack */
    cr_expect_eq(metric_span_bin(22.6), 45);
    cr_expect_eq(metric_span_bin(180.0), METRIC_SPAN_BINS - 1);
    cr_expect_eq(metric_span_bin(300.0), METRIC_SPAN_BINS - 1);
    cr_expect_eq(metric_span_bin(NAN), 0);
    cr_expect(metric_span_limit_ok(22.5));
    cr_expect(metric_span_limit_ok(0.5));
    cr_expect(metric_span_limit_ok(179.5));
    cr_expect_not(metric_span_limit_ok(0));
    cr_expect_not(metric_span_limit_ok(22.4));
    cr_expect_not(metric_span_limit_ok(180));
    cr_expect_not(metric_span_limit_ok(NAN));
}

/* A square of four quads whose boundary is also given as an 8-edge "circle" curve: the score
 * term is the share of those edges over the limit. */
Test(metric_curves, score_term_is_share_over_limit)
{
    struct mesh m;
    struct metric_stats st;
    struct metric_settings set;
    struct metric_score sc;
    mesh_init(&m);
    uint32_t n[9];
    for (int j = 0; j < 3; j++)
        for (int i = 0; i < 3; i++)
            n[3 * j + i] = node(&m, i, j);
    for (int j = 0; j < 2; j++)
        for (int i = 0; i < 2; i++) {
            uint32_t q[4] = {n[3 * j + i], n[3 * j + i + 1], n[3 * j + i + 4], n[3 * j + i + 3]};
            cr_assert_eq(mesh_add_elem(&m, MESH_GMSH_QUAD4, m.nelems + 1, 1, q), 0);
        }
    circle(&m, 5, 8, 10, 10, 1); /* 8 edges of 45 degrees */
    arc(&m, 6, 4, 20, 20, 1, 0, 60); /* 4 edges of 15 degrees */
    cr_assert_eq(metric_measure(&m, 0, &st), 0);
    cr_expect_eq(st.version, METRIC_STATS_VERSION);
    cr_expect_eq(st.curves.curves, 2);
    cr_expect_eq(st.curves.edges, 12);
    metric_settings_default(&set);
    set.weights.resolution = 4;
    metric_score(&st, &set, &sc);
    cr_expect_eq(sc.curve_over, 8);
    cr_expect_float_eq(sc.resolution, 8.0 / 12.0, 1e-12);
    double without = sc.total;
    set.weights.resolution = 0;
    metric_score(&st, &set, &sc);
    cr_expect_float_eq(without - sc.total, 4 * 8.0 / 12.0, 1e-12);
    set.max_span_deg = 45;
    metric_score(&st, &set, &sc);
    cr_expect_eq(sc.curve_over, 0);
    cr_expect_float_eq(sc.resolution, 0.0, 1e-12);
    mesh_free(&m);

    /* no curved curves: the term does not apply */
    memset(&st, 0, sizeof st);
    metric_score(&st, &set, &sc);
    cr_expect(isnan(sc.resolution));
}

Test(metric_curves, arc_in_3d_reads_as_in_the_plane)
{
    /* a quarter arc of 5 edges in the plane x = y (rotated out of xy): 18 degrees each */
    struct mesh m;
    mesh_init(&m);
    uint32_t first = (uint32_t)m.nnodes;
    for (int i = 0; i <= 5; i++) {
        double t = 90.0 * i / 5 * PI / 180, r = 2;
        cr_assert(mesh_add_node(&m, m.nnodes + 1, r * cos(t) / sqrt(2), r * cos(t) / sqrt(2),
                                r * sin(t)) >= 0);
    }
    for (uint32_t i = 0; i < 5; i++)
        line(&m, 9, first + i, first + i + 1);
    struct metric_curve_stats cs = measure(&m);
    cr_expect_eq(cs.curves, 1);
    cr_expect_eq(cs.edges, 5);
    cr_expect_float_eq(cs.span_max, 18.0, 1e-9);
    cr_expect_eq(cs.hist[metric_span_bin(18.0)], 5);
    mesh_free(&m);
}
