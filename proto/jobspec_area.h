/* jobspec_area.h: the "areas" field of job.submit (proto/PROTOCOL.md, "Area jobs") — one
 * optimization per surface of a multi-surface model, delivered as one conforming mesh — and
 * its phase 1: the node count of every curve the areas share, fixed before any area is
 * optimized, so that two areas' meshes agree on every shared curve by construction.
 *
 * Pure validation and planning, like the rest of proto/: it knows the model only through the
 * worker's inspection ("topology", adapters/PROTOCOL.md), never meshes, never opens the store.
 */
#ifndef PROTO_JOBSPEC_AREA_H
#define PROTO_JOBSPEC_AREA_H

#include <stddef.h>

#include <jansson.h>

#include "rpc.h"

#define JOBSPEC_AREA_MAX 200           /* areas one job may optimize */
#define JOBSPEC_AREA_MAX_NODES 100000  /* nodes one curve may be given */

/* Takes "areas" out of job.submit's params (borrowed) so the rest validates as an ordinary
 * job: *job_params is a new reference to params without it, *areas a new reference to the
 * checked, normalized field or NULL when there is none:
 *   {"select": "each" | [surface tag or physical surface name, ...],
 *    "curves": {"<curve tag>": nodes, ...}  (the user's overrides, {} by default),
 *    "even": true,  (each area's boundary gets an even number of edges: quads need it)
 *    "divisions": "matched" | "classes" | "areas" | "plan",  (one count per class of opposite
 *                 sides, fixed or chosen by the class's first area; or each curve on its own,
 *                 chosen by its first wave's area or fixed)
 *    "size": h,  (optional: what the plan divides by in metric.size's place)
 *    "mapped": true,  (four-sided areas whose opposite sides match: structured grids)
 *    "counts": "grid" | "ceil"}  (with "matched" and "mapped": each class's count chosen for
 *                 the structured grids of its areas, or ceil(L / S))
 * The given form may be that object, or just its "select" ("each", or the list).
 * Returns 0, or -1 with e set (-32602 naming the field). */
int jobspec_area_split(const json_t *params, json_t **job_params, json_t **areas,
                       struct rpc_error *e);

/* Attaches `areas` (stolen, also on failure) to the normalized spec as "areas", after checking
 * what an area job needs of the rest: a target size (metric.size: phase 1 divides curves by
 * it), no study, and Mesh.SubdivisionAlgorithm not a variable (it splits boundary edges, so
 * neighbours would disagree). Returns 0, or -1 with e set. */
int jobspec_area_attach(json_t *spec, json_t *areas, struct rpc_error *e);

/* Phase 1: resolves spec.areas.select against the loaded model's topology (`inspection`, the
 * worker's inspect answer, borrowed) and writes into spec.areas:
 *   "list": [{"surface": tag, "name": its physical surface name or "", "curves": [[curve tag,
 *             nodes], ...] (its boundary, as the worker fixes it), and with "mapped" for a
 *             four-sided area "mapped": [its side 0..3 of each entry of "curves"] (the worker
 *             meshes it as a structured grid when opposite sides get equal edges)}, ...]
 *   "curves": every curve of those areas -> its node count
 *   "classes" (with "matched" and "classes"): [{"curves", "nodes", "step", "surface"}, ...]
 * With "matched" (the default) and "classes" the curves are put in classes (opposite sides of
 * every four-sided area, its corners from the topology's "turns": jobspec_area_int.h) and a
 * class gets max(1, ceil(L / S)) edges, L its longest curve (with "matched", "mapped" and
 * "counts": "grid" then up to twice that, as a model of the metric on the four-sided areas'
 * structured grids prefers: plan_grid_counts); with "areas" and "plan" a curve of
 * length L gets max(2, round(L / S) + 1) nodes (S: areas.size, else metric.size); the user's
 * counts win either way. With "even", an area whose boundary has an odd number of edges gets
 * one more on a class of its own (one no other area uses oddly) or, through a path of
 * neighbours, on shared classes up to another odd area, so every area ends even.
 * With "classes" each class is chosen by the first area that uses it (its entry's "classes"
 * and "free"; "wave" and "pending" as below). With "divisions": "areas" each area chooses
 * the counts of some curves:
 * the areas are put in waves (in list order, each area the first wave none of its earlier
 * neighbours is in: areas of one wave share no curve), and a curve the user did not give
 * belongs to the area of the earliest wave among those that use it. An area's entry then has
 *   "free": [curve tag, ...] (the curves it chooses: the worker divides them by the area's own
 *            size under its parameters, see adapters/PROTOCOL.md), "wave", "size" (S),
 *   "even", and "pending": true in every wave after the first: its other curves' counts are
 *           the plan's until the areas that choose them have ended (daemon/sched_area.c).
 * "divisions": "plan" keeps every count the plan's. Returns 0, or -1 with e set (-32602
 * on params.areas: a name or tag the model lacks, an inspection without topology, an odd area
 * whose curves are all the user's). */
int jobspec_area_plan(json_t *spec, const json_t *inspection, struct rpc_error *e);

/* The worker's "area" of an evaluation of area job `spec` (borrowed; new reference, NULL when
 * out of memory): its surface and curves, and, when it chooses curves, "free", "size" and
 * "even" (adapters/PROTOCOL.md, "mesh"). */
json_t *jobspec_area_request(const json_t *spec);

/* Whether area job `spec` still waits for the counts of curves an earlier wave chooses. */
int jobspec_area_pending(const json_t *spec);

/* How many areas a planned spec has (0: not an area job). */
size_t jobspec_area_count(const json_t *spec);

/* The spec of area i's own optimization (new reference; NULL when out of memory or i is out
 * of range): `spec` without "areas", with "area": {"surface", "name", "curves"}. What decides
 * its meshes is only "surface" and "curves": jobspec_area_key says so as one number. */
json_t *jobspec_area_child(const json_t *spec, size_t i);

/* A fingerprint of an area's surface and curve counts (spec.area, borrowed) below 2^53, for
 * the clone key (a key takes numbers); -1 when the spec has no area. */
long long jobspec_area_key(const json_t *spec);

#endif
