/* jobspec.h: validates `job.submit` params (proto/PROTOCOL.md) and turns them into the
 * normalized job spec the daemon stores and runs: every default filled in, the GA preset
 * expanded, variables resolved against the adapter's parameter space, geometry decoded or its
 * path resolved inside the operator's allowed directories.
 *
 * Pure validation: it reads files only to take a geometry path's bytes (once, through the one
 * descriptor it checked), never opens a socket or the database, and knows adapters only through
 * the description JSON it is given: their parameter spaces are read and checked with the
 * worker's own adapters/space.h, their formats are the description's "formats".
 */
#ifndef PROTO_JOBSPEC_H
#define PROTO_JOBSPEC_H

#include <stddef.h>

#include <jansson.h>

#include "../ga/ga.h"
#include "../mesh/metric.h"
#include "../mesh/sweep.h"
#include "rpc.h"

#define JOBSPEC_MAX_VARIABLES 32
#define JOBSPEC_DEFAULT_MAX_GEOMETRY (8u << 20)
#define JOBSPEC_MAX_SEED 9007199254740992LL /* 2^53: exact in every JSON implementation */
#define JOBSPEC_MAX_WARM_START 16            /* earlier jobs a job.submit may start from */
#define JOBSPEC_MAX_STARTS 16                /* start designs a job may seed */

/* What the operator allows. */
struct jobspec_limits {
    size_t max_geometry;              /* decoded geometry bytes; 0 = the default */
    const char *const *geometry_dirs; /* directories a geometry path may lie in (borrowed); */
    size_t ngeometry_dirs;            /*   none: every path is refused */
};

/* A validated job. */
struct jobspec {
    json_t *spec;            /* owned: the normalized spec (below) */
    unsigned char *geometry; /* owned: the geometry's bytes, decoded inline content or the
                                file behind the path as read when it was checked */
    size_t geometry_len;     /* their length */
    char *geometry_path;     /* owned: the realpath of a path geometry; NULL for inline */
};

/* The normalized spec (every field always present):
 *   {"project": "default", "adapter": "gmsh", "mesher_version": "4.8.4" | null,
 *    "geometry": {"format": "geo", "source": "content" | "content_base64" | "path",
 *                 "path": "/real/path" (path only), "bytes": N, "name"?: "main.geo",
 *                 "files"?: [{"name": "part.step", "source", "path"?, "bytes"}]},
 *     (a bundle has "files" and its "name"; js->geometry then holds every file, packed)
 *    "variables": [{"name", "type": "real"|"int", "min", "max", "bits", "default"} |
 *                  {"name", "type": "categorical", "values": [...], "bits", "default"} |
 *                  {"name", "type": "bool", "bits": 1, "default"}],
 *    "fixed": {every other parameter of the space: its value (given, or the default)},
 *    "ga": {"preset", "initial_population", "population", "max_generations", "crossover",
 *           "mutation", "converge_n", "converge_tol", "max_iterations",
 *           "selection": "roulette"|"tournament", "tournament_size", "stratified",
 *           "clone_retries", "guided", "surrogate": "parzen"|"gp"},
 *    "metric": {metric_settings_to_json form},
 *    "seed": 0, "priority": 0,
 *    "warm_start": [earlier job ids as given, [] by default; the daemon checks them],
 *    "starts": [start designs seeded into generation 1 after the warm starts: objects
 *               {parameter: number | {"relative": r}}; given, or the adapter's for the guided
 *               preset, [] for the others and for a study],
 *    "sweep": (only when given) {"extrude": [dx, dy, dz]} or {"revolve": {"axis": [x, y, z],
 *              "point": [x, y, z], "angle": degrees}}, with "layers": n | null,
 *              "layer_size": length (resolved from {"relative": r}) | null,
 *              "score": "seed" | "volume"}
 * The daemon adds the geometry's hash itself. */

/* Validates `params` (borrowed; NULL = absent) of job.submit. `adapters` (borrowed) is an
 * object mapping each registered adapter's name to its description:
 *   {"version": "4.8.4", "parameters": [worker describe form, adapters/space.h],
 *    "formats": ["geo", ...], "recommended"?: [variables as job.submit takes them],
 *    "starts"?: [start designs as job.submit's "starts" takes them]}
 * (the worker's describe answer; "formats" missing: any format name is taken).
 * A geometry of the format the description names as "script_check" ("geo") must pass the
 * untrusted-.geo check (adapters/geo_check.h).
 * Returns 0 with *out filled (release with jobspec_free), or -1 with *e set: -32602 naming
 * the field, -32004 for an unknown adapter, -32002 for a geometry over the size limit, -32005
 * for a script the check refuses,
 * -32603 for a malformed adapter description or out of memory. *out is untouched on error. */
int jobspec_validate(const json_t *params, const json_t *adapters,
                     const struct jobspec_limits *limits, struct jobspec *out,
                     struct rpc_error *e);
void jobspec_free(struct jobspec *js);

/* The geometry object alone (history.query, or a job.submit geometry), named `where`
 * ("params.geometry") in messages. `adapter_formats` (borrowed, may be NULL: any format
 * name) is the adapter's description's "formats", the only formats taken. On success *norm is a new reference to the spec's "geometry" form and the bytes or
 * path go into js->geometry / geometry_len / geometry_path (js->spec untouched). */
int jobspec_geometry(const json_t *geometry, const char *where, const json_t *adapter_formats,
                     const struct jobspec_limits *limits, json_t **norm, struct jobspec *js,
                     struct rpc_error *e);

/* The format the geometry of a normalized spec's "geometry" (borrowed) is stored and sent to
 * the worker under: its "format", or "bundle" for a bundle (adapters/geo_bundle.h: the main
 * file and the files it names, packed into js->geometry). Borrowed from the spec. */
const char *jobspec_geometry_file_format(const json_t *geometry);

/* The variables a job gets without "variables", in normalized form, for adapters.list.
 * Returns a new reference, or NULL with *e set (-32603: the description is malformed). */
json_t *jobspec_recommended(const json_t *adapter, struct rpc_error *e);

/* ---- using a normalized spec (borrowed; as made by jobspec_validate) ---- */

/* The GA's design space: fills vars[0..*n) (names borrowed from spec; valid while it is);
 * cap >= JOBSPEC_MAX_VARIABLES always suffices. Returns 0 or -1 (malformed spec). */
int jobspec_ga_space(const json_t *spec, struct ga_var *vars, size_t cap, size_t *n);
/* The GA's settings. Returns 0 or -1. */
int jobspec_ga_config(const json_t *spec, struct ga_config *cfg);
/* Every parameter's value for GA decoded values (nvars doubles; categoricals as indices into
 * the variable's "values"): "fixed" plus the variables. New reference, NULL on error. */
json_t *jobspec_params(const json_t *spec, const double *values);
/* The adapter's default design in GA decoded form, for ga_seed_design. Returns 0, or -1 when
 * a default lies outside a narrowed variable (a categorical default not in "values"; a
 * real/int default is then clamped into the range and 1 is returned). */
int jobspec_default_values(const json_t *spec, double *values);
/* The GA decoded values (nvars doubles) of a resolved parameter set: `params` (borrowed) maps
 * every parameter to its absolute value, as the store keeps evaluations; `size` is the target
 * size those were resolved with, to turn an absolute length back into a relative variable's
 * fraction. Strict (clamp 0): 0 when every variable is present and inside this spec's space
 * (a categorical one of its values, an int an integer, a bool 0/1), else 1 with values
 * unspecified. Clamped (clamp 1): a value outside is clamped into its range, a missing or
 * inexpressible one takes the variable's default; 0 when nothing had to change, else 1.
 * -1: a malformed spec or params not an object. */
int jobspec_values_from_params(const json_t *spec, const json_t *params, double size,
                               int clamp, double *values);
/* The GA decoded values (nvars doubles) of start design `start` (borrowed; one of the spec's
 * "starts"): a relative length against the spec's own metric.size, then as
 * jobspec_values_from_params clamped (a variable the start does not set at its default, a
 * parameter that is no variable ignored). 0, 1 when something had to change, -1 when the
 * spec or the start is malformed. */
int jobspec_start_values(const json_t *spec, const json_t *start, double *values);

/* The spec's "sweep" as mesh/sweep.h takes it: 1 with *out filled, 0 when the job sweeps
 * nothing (*out zeroed), -1 for a malformed one. */
int jobspec_sweep(const json_t *spec, struct sweep_spec *out);
/* The job's metric settings (already read from its "metric") for a sweep that scores the
 * volume: ms->score_volume and ms->sweep set from the spec's "sweep", else score_volume 0. */
void jobspec_sweep_metric(const json_t *spec, struct metric_settings *ms);

#endif
