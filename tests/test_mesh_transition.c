/* test_mesh_transition.c: mesh/mesh_transition.c — the structured transition of a four-sided
 * area whose long sides are 2 k edges apart, on a flat rectangle: its counts, every inner edge
 * shared by two quadrangles and the boundary's by one, all counter-clockwise, and what it
 * refuses. */
#include <criterion/criterion.h>
#include <stdlib.h>

#include "../mesh/mesh.h"
#include "../mesh/mesh_transition.h"

/* The runs of a w x l rectangle with m edges across and nf, nm along. */
static double *run_points(long n, double x0, double y0, double x1, double y1)
{
    double *p = malloc(2 * (size_t)(n + 1) * sizeof *p);
    cr_assert(p);
    for (long i = 0; i <= n; i++) {
        p[2 * i] = x0 + (x1 - x0) * (double)i / (double)n;
        p[2 * i + 1] = y0 + (y1 - y0) * (double)i / (double)n;
    }
    return p;
}

static void check(long m, long nf, long nm)
{
    double w = 1.0, l = 3.0;
    double *b = run_points(m, 0, 0, w, 0), *t = run_points(m, 0, l, w, l);
    double *f = run_points(nf, 0, 0, 0, l), *n = run_points(nm, w, 0, w, l);
    struct mesh_transition tr;
    cr_assert_eq(mesh_transition_build(&tr, b, t, f, n, m, nf, nm), 0);
    long k = (nm - nf) / 2;
    /* the template column: nf - k cells and k templates of 4; then m - 1 columns of nm */
    cr_expect_eq(tr.nquads, (size_t)(nf - k + 4 * k + (m - 1) * nm), "m %ld nf %ld nm %ld", m,
                 nf, nm);
    cr_expect_eq(tr.nboundary, (size_t)(2 * m + nf + nm));
    cr_expect_eq(tr.ninterior, (size_t)((m - 1) * (nm - 1) + 2 * k));
    size_t nn = tr.nboundary + tr.ninterior;
    double *xy = malloc(2 * nn * sizeof *xy);
    cr_assert(xy);
    const double *runs[4] = {b, t, f, n};
    long len[4] = {m, m, nf, nm};
    for (int r = 0; r < 4; r++)
        for (long i = 0; i <= len[r]; i++) {
            size_t id = mesh_transition_id(&tr, (enum mesh_transition_run)r, i);
            cr_assert_lt(id, tr.nboundary);
            xy[2 * id] = runs[r][2 * i];
            xy[2 * id + 1] = runs[r][2 * i + 1];
        }
    for (size_t i = 0; i < tr.ninterior; i++) {
        xy[2 * (tr.nboundary + i)] = tr.uv[2 * i];
        xy[2 * (tr.nboundary + i) + 1] = tr.uv[2 * i + 1];
        /* inside the rectangle */
        cr_expect(tr.uv[2 * i] > 0 && tr.uv[2 * i] < w && tr.uv[2 * i + 1] > 0 &&
                  tr.uv[2 * i + 1] < l);
    }
    /* every quadrangle convex and counter-clockwise; edges: inner ones twice, opposite
     * directions, the boundary's once */
    size_t ne = 0, *ea = malloc(4 * tr.nquads * sizeof *ea), *eb = malloc(4 * tr.nquads *
                                                                          sizeof *eb);
    int *en = malloc(4 * tr.nquads * sizeof *en);
    cr_assert(ea && eb && en);
    for (size_t q = 0; q < tr.nquads; q++)
        for (int v = 0; v < 4; v++) {
            size_t p0 = tr.quads[4 * q + v], p1 = tr.quads[4 * q + (v + 1) % 4];
            size_t p2 = tr.quads[4 * q + (v + 2) % 4];
            double cross = (xy[2 * p1] - xy[2 * p0]) * (xy[2 * p2 + 1] - xy[2 * p1 + 1]) -
                           (xy[2 * p1 + 1] - xy[2 * p0 + 1]) * (xy[2 * p2] - xy[2 * p1]);
            cr_expect_gt(cross, 0, "quadrangle %zu turns the wrong way at corner %d", q, v);
            size_t i;
            for (i = 0; i < ne; i++)
                if (ea[i] == p1 && eb[i] == p0)
                    break;
            if (i < ne) {
                en[i]++;
            } else {
                ea[ne] = p0, eb[ne] = p1, en[ne++] = 1;
            }
        }
    size_t open = 0;
    for (size_t i = 0; i < ne; i++) {
        cr_expect_leq(en[i], 2);
        if (en[i] == 1) {
            open++;
            cr_expect(ea[i] < tr.nboundary && eb[i] < tr.nboundary, "an open edge inside");
        }
    }
    cr_expect_eq(open, (size_t)(2 * m + nf + nm));
    /* Euler for a disc */
    cr_expect_eq((long)nn - (long)ne + (long)tr.nquads, 1);
    free(ea);
    free(eb);
    free(en);
    free(xy);
    mesh_transition_free(&tr);
    free(b);
    free(t);
    free(f);
    free(n);
}

Test(mesh_transition, templates_keep_every_edge_shared_and_every_quad_convex)
{
    check(4, 17, 19);
    check(1, 10, 12); /* one column: the template column is the whole strip */
    check(3, 8, 12);  /* two templates */
    check(2, 3, 9);   /* k = nf: every cell of the column a template */
}

Test(mesh_transition, refuses_counts_that_take_none)
{
    double p[64] = {0};
    struct mesh_transition tr;
    cr_expect_eq(mesh_transition_build(&tr, p, p, p, p, 2, 5, 5), MESH_EINVAL);
    cr_expect_eq(mesh_transition_build(&tr, p, p, p, p, 2, 5, 6), MESH_EINVAL);
    cr_expect_eq(mesh_transition_build(&tr, p, p, p, p, 0, 5, 7), MESH_EINVAL);
    cr_expect_eq(mesh_transition_build(&tr, p, p, p, p, 2, 2, 8), MESH_EINVAL);
    cr_expect_eq(mesh_transition_build(&tr, p, p, p, p, 2, 7, 5), MESH_EINVAL);
    mesh_transition_free(&tr);
    cr_expect(mesh_transition_fits(1, 1, 3));
    cr_expect(!mesh_transition_fits(1, 1, 5));
}
