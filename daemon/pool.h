/* pool.h: the evaluation pool — keeps N worker processes per adapter running (uv_spawn, pipes),
 * feeds them one JSON request at a time, matches their answers, and turns every way a worker can
 * fail (crash, hang, garbage, missing executable) into a failed evaluation with a precise reason.
 * It knows nothing of jobs, sockets or SQLite; what a request means is the worker's business
 * (adapters/PROTOCOL.md).
 *
 * Process lifetime, in short: each worker makes its own process group at start (a launcher is
 * started in a session of its own), so the worker and every child it forks form one process
 * group that the pool signals as a whole; the workers stay in the daemon's session, where their
 * scheduling policy weighs against its loop. A worker's
 * death is handled only after both its exit status and EOF on its stdout and stderr have been
 * seen (libuv may report the exit first), so an answer written just before dying is never lost.
 */
#ifndef DAEMON_POOL_H
#define DAEMON_POOL_H

#include <stddef.h>
#include <stdint.h>

#include <jansson.h>
#include <uv.h>

#include "adapters_config.h"

struct pool;
struct pool_adapter; /* private to pool.c */
struct pool_request; /* private to pool.c */

enum pool_status { POOL_OK = 0, POOL_FAILED = 1 };

/* What a submitted request became. Everything in it is borrowed: valid only during the callback
 * (json_incref() `response` to keep it).
 * - POOL_OK: the worker answered "status": "ok"; `response` is its answer, `reason` is NULL.
 * - POOL_FAILED: `reason` says why ("mesher crashed: SIGSEGV", "timeout after 30 s", "worker
 *   answered garbage: ...", "cannot start worker: ...", or the worker's own "reason" when it
 *   answered "status": "failed", in which case `response` is that answer; otherwise NULL).
 * In `response`, "id" is the caller's own "id" again (or absent if the request had none). */
struct pool_result {
    enum pool_status status;
    json_t *response;
    const char *reason;
    const char *worker; /* "gmsh#1", or NULL when no worker took the request */
};

typedef void pool_done_cb(const struct pool_result *result, void *data);
typedef void pool_close_cb(struct pool *pool);
/* One line a worker wrote on stderr (without the newline; long lines arrive in pieces). */
typedef void pool_log_cb(const char *worker, const char *line, void *data);

/* Tunables; a zero field takes the default named next to it. */
struct pool_options {
    size_t max_line;            /* longest response line in bytes; 1 MiB */
    unsigned kill_grace_ms;     /* SIGTERM -> SIGKILL, and stdin close -> SIGTERM on shutdown; 2000 */
    unsigned timeout_grace_ms;  /* added to an adapter's timeout before the pool kills the worker
                                   (the worker enforces the timeout itself first);
                                   ADAPTERS_CONFIG_POOL_GRACE_MS */
    unsigned drain_ms;          /* after a worker exits, how long to wait for EOF on its pipes
                                   (a grandchild that escaped its group may hold them); 1000 */
    unsigned restart_base_ms;   /* first backoff step for a worker that dies without ever
                                   answering (or cannot be started); doubles each time; 100 */
    unsigned restart_max_ms;    /* backoff ceiling; 30000 */
    pool_log_cb *log;           /* NULL: "worker: line" on the daemon's stderr */
    void *log_data;
};

struct pool {
    uv_loop_t *loop;
    struct pool_options opt;
    struct pool_adapter **adapters;
    size_t nadapters;
    uint64_t next_id;
    int closing;
    pool_close_cb *close_cb;
    size_t open_handles;     /* the deliver timer + workers not yet closed (pool_close waits) */
    uv_timer_t deliver;      /* delivers failures decided outside a loop callback */
    struct pool_request *deferred_head, *deferred_tail;
};

/* Per-worker counters for a status method. */
struct pool_worker_info {
    char name[64];      /* "gmsh#0" */
    int pid;            /* 0 when no process is running */
    int busy;           /* 1 while a request is in flight */
    uint64_t requests;  /* requests sent to this worker */
    uint64_t failures;  /* of those, how many ended POOL_FAILED (worker-reported ones included) */
    uint64_t restarts;  /* processes started after the first one */
};

/* Prepares an empty pool on `loop`. `opt` is copied; NULL means all defaults. Ignores SIGPIPE for
 * the whole process (a write to a worker that just died must fail with EPIPE, not kill the
 * daemon). Returns 0 or a negative uv error code. */
int pool_init(struct pool *pool, uv_loop_t *loop, const struct pool_options *opt);

/* Registers adapter `e` (copied: the pool keeps no pointer into it) and starts its e->instances
 * workers with the argv of adapters_config_argv(e). A worker that cannot be started does not
 * make this fail: it is retried with backoff, and the adapter's requests fail with "cannot start
 * worker: ..." while none of its workers runs. Returns 0, UV_EEXIST for a name already added,
 * UV_EINVAL, UV_ENOMEM, or UV_ECANCELED after pool_close(); writes a message into err. */
int pool_add(struct pool *pool, const struct adapter_entry *e, char *err, size_t errlen);

/* Takes adapter `name` out of the pool, for a registry reload that replaces an adapter nobody
 * uses (one that never described itself): its queued requests fail with "adapter removed",
 * its workers are stopped as pool_close() stops them (stdin closed, a request in flight gets
 * kill_grace_ms to finish, then SIGTERM and SIGKILL), and the name is free for pool_add() at
 * once. Returns 0 or UV_ENOENT. */
int pool_retire(struct pool *pool, const char *name);

/* Queues `request` (a JSON object with "op" and the rest of a worker request) for adapter
 * `adapter`; it goes to the first idle worker, in submission order. Steals the reference to
 * `request`, also when it fails (so json_pack() can be passed directly); the pool replaces its
 * "id" with its own and restores the caller's in the response. `cb` is called exactly once,
 * later, from the loop — unless this returns an error (UV_EINVAL: NULL/not an object; UV_ENOENT:
 * no such adapter; UV_ECANCELED: pool closing; UV_ENOMEM), in which case it is never called. */
int pool_submit(struct pool *pool, const char *adapter, json_t *request, pool_done_cb *cb,
                void *data);

/* Stops every worker: queued requests fail with "pool closed" (their callbacks run before this
 * returns), each worker's stdin is closed so it can finish its request and exit, then SIGTERM and
 * SIGKILL to its process group after kill_grace_ms each. `cb` (may be NULL) runs once every
 * process is reaped and every handle is closed; the pool's memory may be freed from it. */
void pool_close(struct pool *pool, pool_close_cb *cb);

/* Number of workers over all adapters, and the counters of worker `i` (0-based, in the order
 * adapters were added). Returns 0 or UV_EINVAL for an index out of range. */
size_t pool_worker_count(const struct pool *pool);
int pool_worker_info(const struct pool *pool, size_t i, struct pool_worker_info *out);

/* Everything above as JSON for a status method: {"adapters": [{"name", "queued", "start_error"
 * (string or null), "workers": [{"name", "pid", "busy", "requests", "failures", "restarts"}]}]}.
 * Returns a new reference, NULL when out of memory. */
json_t *pool_stats(const struct pool *pool);

#endif
