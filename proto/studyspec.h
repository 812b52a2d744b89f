/* studyspec.h: the "study" member of job.submit (proto/PROTOCOL.md, "Design-space studies"):
 * two parameters swept over a grid instead of a GA. It turns the request into an ordinary job
 * spec whose two variables are the swept parameters (so jobspec_validate checks names and
 * ranges against the adapter), and says which grid point is which.
 *
 * Pure validation and arithmetic, like jobspec.h: no sockets, no database.
 */
#ifndef PROTO_STUDYSPEC_H
#define PROTO_STUDYSPEC_H

#include <stddef.h>

#include <jansson.h>

#include "../pictures/study_map.h"
#include "rpc.h"

#define STUDYSPEC_MAX_POINTS 1024 /* a grid is meshed point by point: bound it */

/* Splits job.submit `params` (borrowed). Without "study": *job_params is a new reference to
 * params and *study NULL. With it: *study is the validated {"x": axis, "y": axis} (new
 * reference), an axis {"name", "min", "max", "steps"} (a range), {"name", "values"} or
 * {"name"} (a categorical or bool parameter's values, or all of them), and *job_params a copy
 * without it whose "variables" are the two axes and whose "starts" are none (a study must give
 * neither "variables" nor "starts" itself).
 * -1 with *e (-32602). */
int studyspec_split(const json_t *params, json_t **job_params, json_t **study,
                    struct rpc_error *e);

/* Checks each axis's form suits its normalized variable's type (a range for real or int, values
 * or none for categorical or bool), gives a categorical or bool axis the variable's "values"
 * and their count as "steps", and stores `study` (stolen) in spec["study"]. -1 with *e
 * otherwise. */
int studyspec_attach(json_t *spec, json_t *study, struct rpc_error *e);

/* Grid size of a normalized study spec: 0 if the spec is not a study. */
size_t studyspec_points(const json_t *spec, size_t *nx, size_t *ny);
/* The variables' values (GA decoded form, for jobspec_params: a categorical's index into its
 * values) of point i = iy * nx + ix. */
int studyspec_point(const json_t *spec, size_t i, double values[2]);

/* The score matrix from the job's trajectory rows (store_job_evals form, borrowed): a study's
 * point i is recorded as generation i + 1 (generation 0 is the reference mesh). */
int studyspec_matrix(const json_t *spec, const json_t *evals, struct study_map *m);

#endif
