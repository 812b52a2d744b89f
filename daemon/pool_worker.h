/* pool_worker.h: one worker process as the pool drives it — spawning it, the one request in
 * flight, reading its answer or deciding how it failed, the kill escalation, draining its pipes,
 * and restarting it with backoff. Private to daemon/pool.c, which owns every struct pool_worker;
 * this module knows nothing of adapters, queues or the pool's public API, and reports upwards
 * only through the `owner` callbacks.
 */
#ifndef DAEMON_POOL_WORKER_H
#define DAEMON_POOL_WORKER_H

#include <stddef.h>
#include <stdint.h>

#include <jansson.h>
#include <uv.h>

#include "pool.h"

#define POOL_REASON 512

/* One submitted request. Owned by the pool's queue, then by the worker it was sent to, then
 * handed back to the owner's `finish`. */
struct pool_request {
    struct pool_request *next; /* the owner's list link */
    char *line;          /* the encoded request with its '\n'; the write takes it when sent */
    size_t len;
    json_t *caller_id;   /* the caller's "id" (owned) or NULL */
    uint64_t id;         /* the pool's id, the one the worker must echo */
    pool_done_cb *cb;
    void *data;
    char reason[POOL_REASON]; /* for a failure the owner delivers later */
    /* Geometry shipping (adapters with ship_geometry, pool.c): the request as submitted, kept so
     * its line can be re-encoded with the geometry's content for a worker that lacks it, and
     * that geometry's sha256. NULL / "" otherwise. */
    json_t *request;
    char ship_sha[65];
    int shipped;         /* the line sent carries geometry.content_base64 */
    char *output;        /* output.path of a request asked to return its mesh inline (owned) */
    char worker[64];     /* set by pool_worker_send() */
};

struct pool_worker;

/* What a worker tells its owner, always with the worker in a consistent state, so the owner may
 * send to this worker or stop it. `idle` is also called from inside pool_worker_init() (and so
 * must not call user callbacks: it only sends queued requests); the others come from loop
 * callbacks only. */
struct pool_worker_owner {
    /* `req` ended; it is no longer the worker's. `response` and `reason` are borrowed. */
    void (*finish)(struct pool_worker *w, struct pool_request *req, enum pool_status status,
                   json_t *response, const char *reason);
    /* The worker can take a request (after a start, and after each answer). */
    void (*idle)(struct pool_worker *w);
    /* `req` was queued behind the request in flight and never started: the worker stopped
     * first. It is the owner's again, to send elsewhere or later. */
    void (*requeue)(struct pool_worker *w, struct pool_request *req);
    /* The process is gone and its handles are closed; a restart follows unless stopping.
     * `start_error` is non-NULL when this life counts as a failed start ("cannot start worker:
     * ..."): the spawn failed, or the process died before it was given anything. */
    void (*down)(struct pool_worker *w, const char *start_error);
    /* After pool_worker_stop(): every handle of the worker is closed; it may be freed. */
    void (*closed)(struct pool_worker *w);
};

/* Borrowed from the owner for the worker's whole life. */
struct pool_worker_config {
    uv_loop_t *loop;
    const struct pool_options *opt; /* defaults already filled in */
    char *const *argv;              /* NULL-terminated; argv[0] is the program */
    unsigned timeout_ms;
    unsigned load_timeout_ms;       /* a request may also wait for its geometry's load */
    /* 1: the program starts in a session of its own (a launcher such as srun, which does not
     * make its own process group, or any worker of a daemon that shares its session with other
     * work, config.h); 0: it stays in the daemon's session and makes its own process group
     * first thing, as meshtune-worker-* do (adapters/PROTOCOL.md). */
    int own_session;
    const struct pool_worker_owner *owner;
};

enum pool_worker_state {
    W_DOWN,     /* no process and its handles are closed; a restart may be pending */
    W_IDLE,     /* running, nothing in flight */
    W_BUSY,     /* running, one request in flight; timer: the request's timeout */
    W_STOPPING, /* being stopped (timeout, garbage, shutdown); timer: the next escalation */
    W_REAPING,  /* dead and drained, its four handles closing */
};

enum pool_worker_timer { T_NONE, T_TIMEOUT, T_TERM, T_KILL, T_DRAIN, T_RESTART };

#define POOL_ERRLINE 1024 /* longest stderr piece forwarded at once */

/* Embedded by the owner (libuv style: a public struct with private fields); the owner reads
 * only `data` and `name`. */
struct pool_worker {
    void *data; /* the owner's */
    const struct pool_worker_config *cfg;
    char name[64];
    uv_process_t proc;
    uv_pipe_t in, out, err;
    unsigned proc_handles; /* of the four above, how many are open (or closing) */
    uv_timer_t timer;
    enum pool_worker_timer action;
    enum pool_worker_state state;
    int stopping;       /* pool_worker_stop() was called: no restart, close when gone */
    int pid;
    int exited, out_eof, err_eof;
    int64_t exit_status;
    int term_signal;
    int discard;        /* stdout is no longer trusted: read and drop until EOF */
    int answered;       /* this life answered at least one request */
    uint64_t requests_this_life;
    char start_error[POOL_REASON]; /* this life failed to start; "" otherwise */
    int cpu;            /* the CPU its processes run on, or -1 (pool_worker_init) */
    unsigned unproductive; /* consecutive lives that ended without an answer */
    struct pool_request *inflight;
    struct pool_request *queued; /* written behind `inflight`, which the worker answers first */
    uint64_t withdrawn; /* the id of a queued request taken back: its answer is dropped */
    char doom[POOL_REASON]; /* why the pool is killing it, for the request still in flight */
    char *line;         /* stdout bytes not yet cut into lines; up to max_line + 1 */
    size_t line_len, line_cap;
    char errline[POOL_ERRLINE + 1];
    size_t errline_len;
    char lastlog[200];  /* last stderr line, quoted in "exited with status" reasons */
    char cluster[400];  /* what the launcher (srun) said happened to this life, e.g.
                                  "Slurm: job step cancelled (...)"; "" if nothing */
    int cluster_rank;   /* how telling `cluster` is; a more telling line replaces it */
    char (*geometries)[65]; /* sha256s this life has been sent the content of (shipping) */
    size_t ngeometries, geometries_cap;
    uint64_t requests, failures, restarts, starts;
};

/* Sets the worker up (it does not own `cfg`) and starts its first process. `cpu` >= 0: every
 * process of this worker's runs on that CPU alone (inherited from its first instruction); -1:
 * wherever the kernel puts it. Never calls an owner callback synchronously. */
void pool_worker_init(struct pool_worker *w, const char *name,
                      const struct pool_worker_config *cfg, int cpu, void *data);

/* 1 when the worker runs and has nothing in flight: pool_worker_send() may be called. */
int pool_worker_idle(const struct pool_worker *w);
/* 1 when a process runs and is not being stopped (idle or busy). */
int pool_worker_live(const struct pool_worker *w);

/* 1 when pool_worker_send() may be called: the worker is idle, or busy with nothing queued
 * behind its request. */
int pool_worker_room(const struct pool_worker *w);

/* Sends `req` (taking it) to a worker with room: it runs at once on an idle worker, else it
 * is queued in the worker's input behind the request in flight, which it follows as soon as
 * the worker has answered. Never calls an owner callback synchronously: if the write fails
 * the worker is killed and its death fails `req` later. */
void pool_worker_send(struct pool_worker *w, struct pool_request *req);

/* Takes back the request queued behind the one in flight (NULL if none), for the owner to
 * fail: the worker still reads it (its line was written), and its answer is dropped. */
struct pool_request *pool_worker_withdraw(struct pool_worker *w);

/* Shutdown: stdin is closed so the worker can finish its request and exit, then SIGTERM and
 * SIGKILL to its group after kill_grace_ms each; no restart. `closed` follows once every
 * handle is closed (never synchronously). */
void pool_worker_stop(struct pool_worker *w);

/* Geometry shipping: whether this worker process has been sent the content of `sha256`, and
 * recording that it has (forgotten when the process ends). add returns 0 or UV_ENOMEM. */
int pool_worker_has_geometry(const struct pool_worker *w, const char *sha256);
int pool_worker_add_geometry(struct pool_worker *w, const char *sha256);

/* Releases the buffers; only after `closed`. */
void pool_worker_free(struct pool_worker *w);

/* Its counters, as pool_worker_info() reports them. */
void pool_worker_info_get(const struct pool_worker *w, struct pool_worker_info *out);

#endif
