/* mesh_transition.h: a structured all-quadrangle mesh of a four-sided area whose opposite
 * sides are m and m edges one way and nf and nm = nf + 2 k the other (k >= 1, k <= nf): what
 * lets two neighbouring strips of an area job take different counts on their long sides
 * (proto/PROTOCOL.md, "Area jobs"). Pure geometry in a parameter plane; the Gmsh adapter maps
 * it onto the surface (adapters/gmsh_area.c), the plan scores it flat (proto/jobspec_area*).
 *
 * The layout: m columns from the few side (xi = 0) to the many side (xi = 1); in the first
 * column k cells spread along it each turn one row into three (the 1-to-3 template: edge A-B
 * on the few side, D-P-Q-C on the column's other line, two nodes E and F at mid-width a third
 * and two thirds of the way, quadrangles A-E-F-B, A-D-P-E, E-P-Q-F, F-Q-C-B), its other cells
 * one to one; the other columns are the many side's nm rows. Row s runs straight across in
 * (xi, eta) from its place on the few side (a base row's, or a third or two thirds into a
 * template's row) to its node on the many side, so the rows shift gradually over the strip's
 * width; positions by transfinite interpolation of the boundary points, then Laplacian
 * smoothing of the interior nodes.
 */
#ifndef MESH_MESH_TRANSITION_H
#define MESH_MESH_TRANSITION_H

#include <stddef.h>

/* The four runs of boundary points, each in the direction of its coordinate: bottom (eta = 0)
 * and top (eta = 1) from xi = 0 to 1, few (xi = 0) and many (xi = 1) from eta = 0 to 1. */
enum mesh_transition_run { MT_BOTTOM, MT_TOP, MT_FEW, MT_MANY };

struct mesh_transition {
    long m, nf, nm;
    size_t nboundary; /* node ids below this are boundary points (mesh_transition_id) */
    size_t ninterior; /* ids nboundary .. nboundary + ninterior - 1 */
    double *uv;       /* 2 per interior node */
    size_t *quads;    /* 4 node ids per quadrangle, counter-clockwise in (xi, eta) */
    size_t nquads;
};

/* The node id of point i of run `run`; a corner has one id whichever run names it (the
 * bottom's and top's). */
size_t mesh_transition_id(const struct mesh_transition *t, enum mesh_transition_run run, long i);

/* Builds the mesh from the runs' points (2 coordinates each: m + 1 on bottom and top, nf + 1
 * on few, nm + 1 on many; the corners the same point on both runs that meet there).
 * 0, MESH_EINVAL (counts that take no transition) or MESH_ENOMEM; free with
 * mesh_transition_free either way. */
int mesh_transition_build(struct mesh_transition *t, const double *bottom, const double *top,
                          const double *few, const double *many, long m, long nf, long nm);

void mesh_transition_free(struct mesh_transition *t);

/* Whether (m, nf, nm) take a transition: m >= 1, nm - nf even and 2 .. 2 nf. */
int mesh_transition_fits(long m, long nf, long nm);

#endif
