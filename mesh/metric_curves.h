/* metric_curves.h: feature resolution — how finely a mesh follows the curved curves of its
 * geometry, the role ANSYS SmartSize's ANGL plays (maximum angle spanned per element on a
 * curved line). Works from the mesh's node classification: the line elements on each geometry
 * curve (MSH 4.1 1D element blocks, MSH 2.2 elementary tags, or an adapter's conversion).
 *
 * The span of a mesh edge on a curve is the angle the curve's tangent turns through between
 * the edge's two nodes. It is exact where the adapter filled in mesh_other.span from the CAD
 * curve, and otherwise estimated from the polyline of the curve's edges:
 *
 *   - the turn at a node v inside the curve's chain (v joins exactly two of its edges, (u, v)
 *     and (v, w)) is the angle between v - u and w - v, in [0, 180] degrees;
 *   - an edge's span is the mean of the turns at those of its two nodes that are inside the
 *     chain; an edge with neither (the curve is meshed by that one edge, or it ends at
 *     branches) spans 0: the mesh shows a straight segment, and the turns at its ends against
 *     the neighbouring curves read the same for a fillet cut by one chord, a chamfer and a
 *     sharp corner, so the estimate never counts them (exact spans do see such a fillet).
 *
 * For N equal edges round a circle both give 360/N; for k equal edges on an arc of angle a
 * both give a/k. A curve is curved when the spans of its edges add up to more than
 * METRIC_CURVED_DEG; only edges on curved curves are counted. Nothing here weighs anything.
 */
#ifndef MESH_METRIC_CURVES_H
#define MESH_METRIC_CURVES_H

#include <stddef.h>
#include <stdint.h>

#include "mesh.h"

#define METRIC_SPAN_BINS 360  /* half-degree bins over (0, 180] */
#define METRIC_CURVED_DEG 1.0 /* a curve turning through less is straight */

/* Raw counts; spans kept as a histogram so that any limit on the grid of METRIC_SPAN_BINS
 * scores a stored evaluation without meshing again. */
struct metric_curve_stats {
    size_t curves;   /* geometry curves found curved */
    size_t edges;    /* mesh edges on them */
    size_t exact;    /* of those, edges whose span came from the mesher's geometry */
    double span_max; /* largest span in degrees (0 without curved edges) */
    /* hist[k]: edges whose span lies in (k/2, (k+1)/2] degrees, after taking 1e-4 degree
     * off every span (rounded coordinates: 16 edges round a circle read from a file span
     * 22.5000001 degrees); 0 in bin 0, above 180 in the last bin. */
    uint32_t hist[METRIC_SPAN_BINS];
};

/* Measures the curves of `m` into *out (zeroed first). Line elements are others of dimension
 * 1 with an entity tag other than 0; their first two nodes are the end nodes, repeated edges
 * of one curve count once. Returns 0 or MESH_ENOMEM. */
int metric_curves_measure(const struct mesh *m, struct metric_curve_stats *out);

/* Bin of a span in degrees (the grid above). */
int metric_span_bin(double span_deg);

/* Edges spanning more than `limit_deg` (a limit accepted by metric_span_limit_ok). */
size_t metric_curves_over(const struct metric_curve_stats *cs, double limit_deg);

/* Whether `deg` is a usable limit: a multiple of 0.5 in [0.5, 179.5]. */
int metric_span_limit_ok(double deg);

#endif
