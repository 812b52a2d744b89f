/* regions.h: problem-specific metrics over named regions of the geometry (paper section 2,
 * "Other necessary mesh evaluation criteria", and section 5.1.1, eq. (4)). Regions are the
 * mesh's physical groups: curves (dim 1, via the line elements on them) and surfaces (dim 2).
 *
 * Three kinds, each with its own raw statistics (counts and lengths only, so a stored evaluation
 * can be re-scored) and one value, lower is better:
 *
 *  thickness       constant element thickness between two named curves A and B, target k.
 *                  From every line element (edge) of A, walk across quads: enter the quad on
 *                  that edge, leave through the opposite edge, and so on; the walk's layer count
 *                  is the number of quads crossed when it arrives at an edge of B. A walk that
 *                  meets a triangle, leaves through a boundary edge that is not B's, or crosses
 *                  more than k quads has no valid count (a mismatch). Walks from B to A are made
 *                  the same way, so a region whose B side has more edges than its A side is not
 *                  missed. An edge with elements on both sides walks both ways and keeps the
 *                  smallest count that arrives. Value: mismatched length / walked length, the
 *                  share of the two curves where the region is not k layers thick.
 *  pattern         eq. (5), 1 - (I + E) / N, over the elements of one named surface: N its
 *                  distinct corner nodes, I those not on its boundary with four of its elements,
 *                  E those on its boundary (edges used by one of its elements) with two.
 *  fillet_pattern  eq. (4), (1 - E3 / E2) + P. A "row" is a strip of quads walked from a
 *                  boundary edge through opposite edges, staying inside an allowed set, stopping
 *                  at a triangle, a boundary, an element outside the set or one it already
 *                  crossed. E1: the quads of the rows started at every edge of the curve
 *                  `blade_start` (where the blade's rows begin), inside the surface `blade`.
 *                  E2: the elements of `region` (default: the whole mesh) not in E1. E3: the
 *                  quads of E2 in rows started at the edges of the short `lateral` curves,
 *                  inside E2. P = 2 when E1 covers less than 75% of the blade's area (our
 *                  reading of "extend less than 75% of the way through the blade region").
 *                  1 - E3/E2 is 0 when E2 is empty.
 *
 * Not the general metric (metric.h owns weights and totals) and nothing of files or the daemon.
 */
#ifndef MESH_REGIONS_H
#define MESH_REGIONS_H

#include <stddef.h>

#include "mesh.h"

#define REGIONS_MAX 8         /* regional metrics per job */
#define REGION_NAME_MAX 64    /* physical names, terminator included */
#define REGION_LATERAL_MAX 4  /* lateral curves of a fillet_pattern */
#define REGION_FILLET_PENALTY 2.0   /* paper 5.1.1: P */
#define REGION_FILLET_REACH 0.75    /* paper 5.1.1: E1 must reach 75% through the blade */

enum region_kind { REGION_THICKNESS = 1, REGION_PATTERN = 2, REGION_FILLET_PATTERN = 3 };

/* One regional metric as configured. A plain value: settings are copied by value. */
struct region_def {
    enum region_kind kind;
    double weight;
    char between[2][REGION_NAME_MAX]; /* thickness: curves A and B */
    int layers;                        /* thickness: target k >= 1 */
    char region[REGION_NAME_MAX];      /* pattern: the surface; fillet_pattern: "" = all */
    char blade[REGION_NAME_MAX];       /* fillet_pattern: blade surface */
    char blade_start[REGION_NAME_MAX]; /* fillet_pattern: curve the blade's rows start at */
    char lateral[REGION_LATERAL_MAX][REGION_NAME_MAX]; /* fillet_pattern: short lateral curves */
    size_t nlateral;
};

/* Raw statistics of one regional metric; only the fields of its kind are meaningful. */
struct region_stats {
    enum region_kind kind;
    /* thickness */
    size_t edges, mismatched;        /* edges of A and B walked, and those without k layers */
    double length, mismatched_length;
    /* pattern */
    size_t nodes, interior4, boundary2;
    /* fillet_pattern */
    size_t e1, e2, e3, blade_elements;
    double e1_area, blade_area;
};

/* Measures defs[0..n) on `m` into out[0..n). Returns 0; MESH_EINVAL with a message naming the
 * region ("regions[1].between[0]: no physical curve named \"x\" in the mesh") when a name is
 * not a physical group of the mesh or the group has no elements; MESH_ENOMEM. */
int regions_measure(const struct mesh *m, const struct region_def *defs, size_t n,
                    struct region_stats *out, char *err, size_t errlen);

/* The value of one regional metric from its raw statistics (unweighted; lower is better).
 * NAN if the statistics are of another kind or empty. Pure arithmetic. */
double region_value(const struct region_def *def, const struct region_stats *st);

/* "thickness", "pattern", "fillet_pattern"; NULL for anything else. Borrowed (static). */
const char *region_kind_name(enum region_kind kind);

#endif
