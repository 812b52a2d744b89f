/* jobspec_int.h: what the job spec's files share (proto/jobspec*.c), private to them.
 * jobspec.c validates the whole job.submit; jobspec_vars.c the variables and fixed values
 * against the adapter's parameter space (adapters/space.h, the worker's own parser and
 * validator) and their use by the GA; jobspec_ga.c the GA settings; jobspec_starts.c the
 * start designs; jobspec_geometry.c the geometry and the path policy.
 */
#ifndef PROTO_JOBSPEC_INT_H
#define PROTO_JOBSPEC_INT_H

#include <jansson.h>

#include "../adapters/space.h"
#include "rpc.h"

/* An adapter's parameter space as its description gives it (owned), and its name (borrowed)
 * for messages. */
struct jobspec_space {
    const char *adapter;
    struct space space;
};

/* Reads desc's "parameters" (the worker's describe form) with adapters/space.h. A malformed
 * description is -1 with -32603: it comes from our own workers, not from the request. */
int jobspec_space_read(struct jobspec_space *s, const char *adapter, const json_t *desc,
                       struct rpc_error *e);
void jobspec_space_release(struct jobspec_space *s);

/* params.variables → the normalized array (new reference), or NULL with *e set. */
json_t *jobspec_variables_normalize(const struct jobspec_space *s, const json_t *list,
                                    const char *where, struct rpc_error *e);
/* The variables a job gets without "variables" (new reference), or NULL with *e set. */
json_t *jobspec_variables_recommended(const struct jobspec_space *s, const json_t *desc,
                                      struct rpc_error *e);
/* The relative variables of `vars` (normalized, changed in place) against the target size:
 * without one, given variables are refused and recommended ones dropped; with one, both ends of
 * each range, resolved (fraction x size), must lie in the parameter's range. 0 or -1. */
int jobspec_variables_sizes(const struct jobspec_space *s, json_t *vars, int given,
                            double size, struct rpc_error *e);
/* params.fixed (borrowed, NULL = none) → every non-variable parameter's value (new
 * reference), or NULL with *e set. size: metric.size, 0 = none. */
json_t *jobspec_fixed_normalize(const struct jobspec_space *s, const json_t *given,
                                const json_t *vars, double size, struct rpc_error *e);

/* params.ga (borrowed, NULL = defaults) → the spec's "ga" (new reference), or NULL. */
json_t *jobspec_ga_normalize(const json_t *ga, struct rpc_error *e);

/* params.starts (borrowed, NULL or null = the default) → the spec's "starts" (new reference;
 * jobspec_starts.c), or NULL with *e set. Without one, a job of the "guided" `preset` gets
 * the description's "starts" (desc, borrowed) that fit it, any other preset none. size:
 * metric.size, 0 = none. */
json_t *jobspec_starts_normalize(const struct jobspec_space *s, const json_t *given,
                                 const json_t *desc, const char *preset, double size,
                                 struct rpc_error *e);

/* params.sweep (borrowed, an object) → the spec's "sweep" (new reference; jobspec_sweep.c),
 * or NULL with *e set. size: metric.size, 0 = none. */
json_t *jobspec_sweep_normalize(const json_t *given, double size, struct rpc_error *e);

#endif
