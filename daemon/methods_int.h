/* methods_int.h: what the method families share — private to daemon/methods*.c, whose public
 * face is methods.h. One file per family: methods_server.c (auth, server.info, adapters.list),
 * methods_job.c (job.submit/cancel, the summaries), methods_status.c (job.get/list, from a
 * cache), methods_result.c (job.result, job.trajectory),
 * methods_watch.c (job.watch/unwatch and a connection's watches), methods_history.c
 * (history.query), methods_mesh.c (job.mesh); methods.c dispatches.
 *
 * The out-of-memory policy, everywhere: a handler that cannot build its whole answer (a
 * jansson call returning NULL or -1, an allocation failing) answers -32603 "out of memory"
 * (methods_oom), never a partial answer and never a different event.
 */
#ifndef DAEMON_METHODS_INT_H
#define DAEMON_METHODS_INT_H

#include <stdint.h>

#include <jansson.h>

#include "../mesh/metric.h"
#include "../proto/jobspec.h"
#include "../proto/rpc.h"
#include "../util/buf.h"
#include "methods.h"
#include "server.h"

#define MESHTUNED_VERSION "0.1.0"

/* A handler: validates `params` (borrowed; NULL means {}), then sets *res (a new reference) and
 * returns 0, or returns -1 with *e set. *res left NULL after 0 is out of memory (a
 * `*res = json_pack(...); return 0;` needs no check of its own). */
typedef int method_fn(struct methods *m, struct conn *c, const json_t *params, json_t **res,
                      struct rpc_error *e);

enum {
    METHOD_BEFORE_AUTH = 1, /* may run before a connection that needs auth has sent it */
    /* *res is {"response": answer, "done": job.done params}: the answer, then the
     * notification (a watch of a job that has already ended). */
    METHOD_ANSWER_THEN_DONE = 2
};

/* A handler that answers with its result already serialized (compact JSON appended to
 * `result`, which holds the answer's line so far: append only), e.g. from a cache; otherwise
 * as method_fn. */
typedef int method_text_fn(struct methods *m, struct conn *c, const json_t *params,
                           struct buf *result, struct rpc_error *e);

/* A handler whose answer may come later (it waits for a worker): it answers exactly once
 * through `reply`, before returning or from a callback (methods_reply_result/_error), or
 * returns -1 with *e set, and the dispatcher answers that error. The answer keeps its place
 * among the connection's answers (conn_reserve). */
struct methods_reply;
typedef int method_later_fn(struct methods *m, struct conn *c, const json_t *params,
                            struct methods_reply *reply, struct rpc_error *e);

struct method {
    const char *name;
    method_fn *fn;        /* one of fn, text and later is set */
    method_text_fn *text;
    unsigned flags;
    method_later_fn *later;
};

/* Each family's table, ended by a {NULL} row. */
extern const struct method methods_server_table[];
extern const struct method methods_job_table[];
extern const struct method methods_status_table[];
extern const struct method methods_result_table[];
extern const struct method methods_watch_table[];
extern const struct method methods_history_table[];
extern const struct method methods_geometry_table[];
extern const struct method methods_mesh_table[];

/* ---- shared by the families (methods.c) ---- */

/* -32603 "out of memory"; returns -1. */
int methods_oom(struct rpc_error *e);
/* -32603 "WHAT: ERR" for a store failure; returns -1. */
int methods_store_error(struct rpc_error *e, const char *what, const char *err);
/* A name a request gives the store (a project, an adapter; NULL: absent) as store_check_name
 * judges it: 0, or -1 with a -32602 naming `field` ("params.adapter") in e. */
int methods_check_name(const char *name, const char *field, struct rpc_error *e);
/* A number, or null for NaN/inf (new reference). */
json_t *methods_num_or_null(double v);
/* The job's metric settings from its stored spec (defaults where it has none). */
void methods_job_metric(const json_t *job, struct metric_settings *ms);
/* params.job's row (*job a new reference), or -1 with -32602/-32003/-32603. */
int methods_load_job(struct methods *m, const json_t *p, int64_t *id, json_t **job,
                     struct rpc_error *e);

/* One entry of a field copy: dst[to] = src[from]. */
struct methods_field {
    const char *to, *from;
};
/* Copies the listed fields of `src` into `dst` (a field `src` lacks is left out), ended by a
 * {NULL} entry. Returns 0, or -1 when out of memory. */
int methods_copy_fields(json_t *dst, const json_t *src, const struct methods_field *fields);

/* ---- across families ---- */

/* methods_server.c: the adapter descriptions jobspec_validate wants: name -> {version,
 * parameters, formats, recommended}. New reference, NULL when out of memory. */
json_t *methods_adapters_json(const struct methods *m);
/* methods_job.c: job.get's summary of a job row (new reference, NULL when out of memory). */
json_t *methods_job_summary(struct methods *m, int64_t id, const json_t *job, int with_spec);
/* methods_job.c: progress, live from the scheduler while active, else from the row. */
json_t *methods_job_progress(struct methods *m, int64_t id, const json_t *job);
/* The public part of the scheduler's live progress (sched_job_progress), as job.get's
 * progress. New reference; NULL when out of memory. */
json_t *methods_progress_public(const json_t *live);
/* methods_job.c: the fields of job.get's progress, in the protocol's order, as the live
 * progress names them. */
extern const struct methods_field methods_progress_fields[];
/* methods_status.c: releases job.get's cache. */
void methods_job_cache_free(struct methods_cache *cache);
/* methods_geometry.c: deferred answers (method_later_fn). A reply for request `req` of `c`
 * (NULL when out of memory or the connection is ending), holding its place in the
 * connection's output and its later requests (conn_reserve); sending frees it. */
struct methods_reply *methods_reply_new(struct conn *c, const struct rpc_request *req);
void methods_reply_result(struct methods_reply *r, json_t *result); /* steals result */
void methods_reply_error(struct methods_reply *r, const struct rpc_error *e);
/* methods_geometry.c: loads a geometry in `adapter`'s worker before anything is made of it
 * (adapters/PROTOCOL.md, "inspect"). `bytes` are written where a job of them keeps them, so
 * the worker that loaded them has them loaded for the job's first evaluation. `name` is the
 * user's name for the file (NULL: "the submitted geometry"). Calls cb exactly once, maybe
 * before returning: with the worker's inspection (borrowed; NULL when the adapter cannot
 * inspect, which accepts the geometry), or with e set: -32005 with the mesher's reason naming
 * `name`, -32603 when the worker failed otherwise (a crash, a timeout). */
/* The user's name for a geometry in messages: the path they gave (`given`, the request's
 * geometry), else the spec's name (a bundle's main file, or the one given). Borrowed; NULL
 * when there is none. */
const char *methods_geometry_name(const json_t *given, const json_t *spec_geometry);
typedef void methods_inspect_cb(struct methods *m, void *data, const json_t *inspection,
                                const struct rpc_error *e);
void methods_inspect(struct methods *m, const char *adapter, const char *format,
                     const void *bytes, size_t len, const char *name, methods_inspect_cb *cb,
                     void *data);
/* Forgets the loads methods_inspect remembers (methods_free). */
void methods_loaded_free(struct methods *m);
/* methods_sweep.c: a mesh (MSH 4.1 text, borrowed) as an answer's mesh object in format
 * `fmt` (0 msh, 1 vtu): {format, version, content}; for a job whose spec (borrowed, may be
 * NULL) has a "sweep", the volume swept from it, with "swept": true. New reference, or NULL
 * with a message in err (err left empty: out of memory). */
json_t *methods_mesh_object(int fmt, const json_t *spec, const char *msh, size_t len, char *err,
                            size_t errlen);
/* methods_sweep.c: the volume report (mesh/metric_volume_json.h) of the sweep of seed mesh
 * `msh` as the job's spec says, under the job's metric `ms`. New reference, or NULL with a
 * message in err (the job sweeps nothing, the sweep refused the seed, out of memory). */
json_t *methods_sweep_volume(const json_t *spec, const struct metric_settings *ms,
                             const char *msh, size_t len, char *err, size_t errlen);
/* methods_watch.c: the connection-closed hook (drops its watches). */
void methods_watch_conn_closed(struct methods *m, struct conn *c);

#endif
