/* eval_cause.h: why an evaluation failed, as far as caching is concerned. Only facts about the
 * parameters may be cached; a geometry that cannot be loaded and an accident of the machine
 * (a full disk, a signal from outside, a shutdown) are not. The worker says which in the
 * "cause" of a failed answer (adapters/PROTOCOL.md); this module reads it, guards against
 * answers and stored rows that predate it, and rewrites a geometry failure so that it names
 * the user's file instead of the daemon's and the worker's internal copies.
 *
 * Pure functions over strings and JSON: no store, no scheduler.
 */
#ifndef DAEMON_EVAL_CAUSE_H
#define DAEMON_EVAL_CAUSE_H

#include <stddef.h>

#include <jansson.h>

enum eval_cause {
    EVAL_CAUSE_PARAMETERS = 0, /* a fact about this parameter set: cached */
    EVAL_CAUSE_GEOMETRY,       /* the geometry cannot be loaded: the job fails at once */
    EVAL_CAUSE_ENVIRONMENT     /* nothing says the parameters are at fault: retried later */
};

/* The cause of a failed evaluation whose worker answer is `response` (borrowed; NULL when there
 * was no answer at all: the worker died, answered garbage, the pool closed) and whose reason is
 * `reason` (may be NULL). No answer is ENVIRONMENT; the answer's "cause" decides otherwise; an
 * answer without one (an older worker, an external mesher) is PARAMETERS unless its reason shows
 * an environmental failure (eval_reason_environmental); an unknown cause is ENVIRONMENT (never
 * cache what we cannot read). */
enum eval_cause eval_cause_of(const json_t *response, const char *reason);

/* "parameters", "geometry" or "environment". */
const char *eval_cause_name(enum eval_cause c);

/* Whether a failure reason shows an accident rather than a property of the parameters: a full
 * disk or another I/O error writing the mesh, the evaluation killed by a signal nobody in the
 * worker sent (SIGKILL or SIGTERM other than at the timeout or the memory limit), a worker or
 * daemon shutting down, a fork that failed. Used for answers without a cause and to refuse
 * stored failures written before causes existed. */
int eval_reason_environmental(const char *reason);

/* Whether a failure reason is a full disk (ENOSPC or EDQUOT): the job waits for space instead
 * of spending its retries. */
int eval_reason_disk_full(const char *reason);

/* Whether a pool-level failure (no answer) says the worker itself stopped answering within its
 * timeout ("timeout after 30 s", daemon/pool_worker.c) with nothing else to blame (a Slurm step
 * that never started adds its own note after a ";"). The worker runs every evaluation in a
 * child it times out itself, so what hangs in the worker is the geometry being loaded. */
int eval_reason_worker_hang(const char *reason);

/* Writes `reason` into out (at most outlen bytes, always terminated) with every path that is
 * the daemon's or a worker's copy of the geometry replaced by `name`: a token containing
 * `hash` (STATE_DIR/geometries/<hash>.geo, a worker's shipped-<hash>.geo) or lying in a
 * worker's scratch folder (".../meshtune-worker-XXXXXX/g1.geo"). */
void eval_reason_rename(const char *reason, const char *hash, const char *name, char *out,
                        size_t outlen);

#endif
