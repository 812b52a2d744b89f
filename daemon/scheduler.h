/* scheduler.h: runs optimization jobs — asks each job's GA for candidates, answers clones from
 * the store, dispatches the rest to the pool fairly across jobs, tells the scores back and
 * checkpoints the GA after every generation so a restarted daemon resumes exactly.
 *
 * It knows nothing of sockets or the wire protocol: the method handlers (daemon/methods.c) call
 * it with normalized job specs (proto/jobspec.h) and subscribe to its events.
 */
#ifndef DAEMON_SCHEDULER_H
#define DAEMON_SCHEDULER_H

#include <errno.h>
#include <stddef.h>
#include <stdint.h>

#include <jansson.h>
#include <uv.h>

#include "../adapters/space.h"
#include "pool.h"
#include "store.h"

/* An adapter as the daemon learned it from its worker's `describe` answer. */
struct sched_adapter {
    char *name;
    char *version;      /* mesher version: part of every clone key */
    struct space space; /* the (operator-overridden) parameter space */
    json_t *describe;   /* the whole describe answer (owned reference) */
    unsigned workers;   /* instances: how many evaluations may be in flight at once */
    unsigned timeout_ms; /* the workers' own evaluation timeout (describe "limits") */
    unsigned inflight;
};

struct sched;
struct sched_job; /* private */

/* Events a watcher receives. `event` is a new object for each call, borrowed by the callback:
 * - "job.progress": {job, seq, generation, params, status, reason?, score, clone, best_score,
 *   meshes, clones, failures, max_iterations}
 * - "job.done": {job, state, stop_reason, best_score, default_score, error?}, sent only once
 *   the job's final state is committed (a job whose last writes fail is paused instead).
 * After "job.done" the watch is over: the scheduler frees it and never calls again. */
typedef void sched_event_cb(const char *method, json_t *event, void *data);
struct sched_watch;

typedef void sched_close_cb(void *data);

struct sched_options {
    const char *state_dir; /* geometries/ and meshes/ live below it */
    size_t max_queued;     /* jobs queued or running over all projects (0: 64) */
    size_t max_per_project;/* jobs queued or running per project (0: 16) */
    unsigned max_retries;  /* re-queues of an evaluation that failed for a reason outside its
                              parameters (no answer, a signal from outside, ...), each after a
                              backoff; then the job fails with the reason (0: 3) */
    unsigned retry_base_ms; /* the first backoff, doubled at each retry (0: 1000) */
    unsigned pause_retry_ms; /* how often a job paused on a failed write tries again (0: 2000) */
};

/* Creates the scheduler. `pool` and `store` are borrowed and must outlive it. */
int sched_new(struct sched **out, uv_loop_t *loop, struct pool *pool, struct store *store,
              const struct sched_options *opt, char *err, size_t errlen);

/* Registers an adapter from its describe answer (borrowed) with `workers` instances. */
int sched_add_adapter(struct sched *s, const char *name, json_t *describe, unsigned workers,
                      char *err, size_t errlen);
/* The adapter called `name`, or NULL (borrowed). */
const struct sched_adapter *sched_find_adapter(const struct sched *s, const char *name);
/* The describe answers of every adapter: [{"name", "version", "parameters", ...}] (new ref). */
json_t *sched_adapters_json(const struct sched *s);

/* Writes a geometry's bytes where jobs keep it (state_dir/geometries/<sha256>.<format>, once)
 * and puts that path into `path`: the path a job of these bytes sends its workers, so a worker
 * that loaded it for job.submit's check (daemon/methods_geometry.c) still has it loaded.
 * Returns 0 or SCHED_ESTORE with a message. */
int sched_geometry_file(struct sched *s, const char *format, const void *data, size_t len,
                        char *path, size_t pathlen, char *err, size_t errlen);
/* Removes a geometry file sched_geometry_file wrote for a check that creates no job, unless a
 * job of these bytes (sha256 `hash`) keeps it. */
void sched_geometry_release(struct sched *s, const char *hash, const char *path);

/* Queues a job. `spec` is a normalized job spec (borrowed; copied): project, adapter,
 * variables, fixed, ga, metric, seed, priority, geometry {format, sha256}; `geometry` and `len`
 * are the geometry's bytes, stored by content hash. On success *id is the new job's id.
 * Errors: SCHED_ELIMIT (too many jobs), SCHED_EADAPTER (unknown adapter), SCHED_EINVAL (a spec
 * the GA refuses), SCHED_ESTORE; each with a message. */
int sched_submit(struct sched *s, json_t *spec, const void *geometry, size_t len, int64_t *id,
                 char *err, size_t errlen);

/* Queues an area job (proto/jobspec_area.h): `spec` (borrowed) is planned (its "areas" has
 * "list"); the job itself and one job per area are created in one transaction, the areas'
 * jobs run as ordinary jobs on the pool, and the job assembles their best meshes into one
 * once all have ended. Errors as sched_submit's. */
int sched_submit_areas(struct sched *s, json_t *spec, const void *geometry, size_t len,
                       int64_t *id, char *err, size_t errlen);
/* The per-area table of area job `row` (store_job_get's form, borrowed), from its areas' rows
 * and its assembled mesh (new reference):
 *   {"areas": [{"surface", "name", "job", "state", "area", "score", "default_score",
 *               "params", "breakdown"}], "total", "default_total", "weighting": "area",
 *    "conformity": {mesh_merge.h's counts} | null}
 * NULL when `row` is not an area job; on a store error the areas it could not read have
 * null fields. */
json_t *sched_area_table(struct store *st, const json_t *row);

/* For an area job the scheduler no longer runs (`spec` its stored spec): sets job.progress's
 * counters in `o` (evaluations, meshes, cached, clones, failures, max_iterations) to the sums
 * of its areas' stored rows, as they were summed while it ran. Returns 1, or 0 when `spec` is
 * not an area job's (o untouched). */
int sched_area_stored_progress(struct store *st, const json_t *spec, json_t *o);

/* Re-loads the queued and running jobs the store holds (after a restart). Call once, after
 * every adapter is added. Jobs whose adapter is missing are marked failed. */
int sched_resume(struct sched *s, char *err, size_t errlen);

/* Cancels a queued or running job: in-flight evaluations still land in the store (they are
 * good history) but nothing new is dispatched for it. SCHED_ENOTFOUND if it is not active. */
int sched_cancel(struct sched *s, int64_t id, char *err, size_t errlen);

/* Live progress of an active job (new reference), or NULL if it is not active. */
json_t *sched_job_progress(const struct sched *s, int64_t id);

/* sched_job_progress's object as plain values, for a caller that keeps the object serialized
 * (job.get): two views whose `same` parts are equal bytes come with objects equal in every
 * field but the clock fields elapsed_s and inflight, which the view holds as the object has
 * them. Cheap: nothing is allocated. */
struct sched_live {
    struct {
        int64_t state, generation, evaluations, meshes, cached, clones, failures, observed,
            notes;
        double best_score, default_score; /* compared as bytes: NaN equals itself */
    } same;
    double elapsed_s;
    int64_t inflight;
};
/* 1 with *v set for an active job; 0 when the job is not active (sched_job_progress returns
 * NULL); SCHED_EINVAL when its object holds what a view does not (a paused job's reason, an
 * area job's counts of its areas): read sched_job_progress then. */
int sched_job_live(const struct sched *s, int64_t id, struct sched_live *v);

/* Subscribes to the events of an active job. Returns SCHED_ENOTFOUND if it is not active (the
 * caller then reads the store). *w identifies the watch for sched_unwatch. */
int sched_watch(struct sched *s, int64_t id, sched_event_cb *cb, void *data,
                struct sched_watch **w);
/* Ends a watch early (its connection closed). Never call it after the watch's "job.done". */
void sched_unwatch(struct sched *s, struct sched_watch *w);

/* Counters for server.info: {"queued", "running", "inflight"} (new reference). */
json_t *sched_stats(const struct sched *s);

/* Stops dispatching, checkpoints every active job and frees the scheduler once no evaluation
 * is in flight any more (the pool must be closed by the caller, which fails what is queued).
 * Jobs stay "running"/"queued" in the store: the next start resumes them. `cb` runs from the
 * loop (never inside this call), after the scheduler's timer is closed and its memory freed,
 * with `data`. A failure of an evaluation still in flight is not stored: it is the
 * shutdown's, not the parameters'. */
void sched_close(struct sched *s, sched_close_cb *cb, void *data);

/* Error codes: 0 or a negative errno value (libuv's convention). */
#define SCHED_EINVAL (-EINVAL)     /* a spec or describe answer the scheduler cannot use */
#define SCHED_ELIMIT (-EAGAIN)     /* too many jobs, or shutting down: try again later */
#define SCHED_EADAPTER (-ENOENT)   /* sched_submit: no such adapter */
#define SCHED_ENOTFOUND (-ENOENT)  /* no such active job */
#define SCHED_ESTORE (-EIO)        /* the store (or the state directory) refused */
#define SCHED_ENOMEM (-ENOMEM)

#endif
