/* worker_int.h: what the worker's files share (adapters/worker*.c), private to them. The worker
 * is one program: worker.c (arguments, the line loop), worker_ops.c (the protocol's requests),
 * worker_geometry.c (the loaded-geometry cache, shipped geometry), worker_zygote.c (the
 * geometry's own process), worker_eval.c (one evaluation, in its child and as the worker sees
 * it). Nothing outside adapters/worker*.c includes this header.
 */
#ifndef ADAPTERS_WORKER_INT_H
#define ADAPTERS_WORKER_INT_H

#include <limits.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <sys/resource.h>
#include <sys/types.h>

#include <jansson.h>

#include "space.h"

#define WORKER_PROTOCOL_VERSION 1
#define WORKER_DEFAULT_MAX_LINE (1024 * 1024)
#define WORKER_DEFAULT_CACHE 8
#define WORKER_MAX_GEOMETRY_BYTES (256u * 1024 * 1024)
#define WORKER_MAX_ANSWER (4u * 1024 * 1024)
/* The largest evaluation blob the zygote takes (its static request buffer). */
#define ZYGOTE_MAX_REQUEST (WORKER_DEFAULT_MAX_LINE * 2)
/* The adapter's own arguments a geometry process is given at most. */
#define GEOMETRY_ARGV_MAX 256

/* Failure causes (adapters/PROTOCOL.md, "Failure causes"): what the daemon may conclude. */
#define CAUSE_PARAMETERS "parameters"
#define CAUSE_GEOMETRY "geometry"
#define CAUSE_ENVIRONMENT "environment"

struct worker_geometry {
    char *path;        /* as the request named it */
    char sha256[65];
    char *dir;         /* the geometry's own folder in the scratch folder: its copy, its meshes */
    char *copy;        /* the private copy the geometry process loaded, in dir */
    uint64_t last_used;
    unsigned outputs;  /* names the meshes written in dir */
    pid_t zygote;      /* the geometry's process (worker_zygote.c) */
    char *inspection;  /* what the mesher saw at the load, JSON text (worker_inspect.c) */
    unsigned reuse_facts; /* what the adapter learnt of it for reusing children (adapter.h) */
    int cmd_fd, status_fd;
    int answer_fd;     /* the evaluation children's answers, straight from them (non-blocking) */
    uint32_t seq;      /* numbers the requests sent to the zygote */
};

struct worker {
    FILE *in, *out;    /* the protocol channel (private descriptors, see worker_claim_stdio) */
    struct space space;
    unsigned timeout_ms;
    uint64_t memory_limit;
    unsigned load_timeout_ms;
    const char *user;  /* who the geometry processes become when the worker is root */
    int adapter_argc;  /* the adapter's own arguments, for each geometry process's init */
    char **adapter_argv;
    int sandbox_warned;
    size_t max_line;
    size_t cache_max;
    struct worker_geometry *cache;
    size_t ncache;
    uint64_t clock;    /* request counter for LRU */
    unsigned copies;   /* names private copies */
    char scratch[PATH_MAX];
};

/* The zygote's first word for an evaluation is the child's pid, or one of these. */
#define ZYGOTE_FORK_FAILED -1
#define ZYGOTE_THREADED -2 /* it has threads, so it does not fork (fork_guard.h) */

/* What the zygote sends the worker on its status pipe about request `seq`: that it started
 * (its child's pid in `pid`, or one of the codes above), and, when the child answered nothing
 * (it crashed, was killed at the timeout) or the adapter runs a mesher of its own (the exec
 * adapter: its CPU time counts), that it ended. A report about an earlier request than the
 * worker waits for (a child that answered and then died) is stale and skipped. */
#define ZYGOTE_STARTED 1
#define ZYGOTE_ENDED 2
struct zygote_report {
    uint32_t seq;
    int32_t kind;         /* ZYGOTE_STARTED or ZYGOTE_ENDED */
    int32_t pid;          /* STARTED */
    int32_t wait_status;  /* ENDED: */
    int64_t maxrss_kb;
    int64_t cpu_us;       /* the evaluation's CPU time, its own processes included */
};

/* What the worker sends the geometry's process for an evaluation, and that process its child:
 * this, then `len` bytes of the evaluation blob. */
struct zygote_request {
    uint32_t len;
    uint32_t seq;         /* the worker's number for it, in every report and answer about it */
    /* 0: the evaluation runs in a fresh child. Else its reuse class: the adapter declares the
     * request reusable (adapter.h) and the class stands for everything else a child keeps from
     * one evaluation to the next (the memory limit), so requests of one class may share a
     * child (worker_zygote.c, "a child that serves several requests"). */
    uint64_t reuse;
};

/* What an evaluation child writes straight to the worker (the geometry's answer pipe, which
 * every child of the zygote inherits): this, then `len` bytes of its answer, in one write. A
 * child that ends before the whole frame is written answered nothing. Then it writes the same
 * frame with `len` 0 on its own pipe to the zygote, which tells the zygote it answered. */
struct eval_frame {
    int64_t maxrss_kb;
    int64_t cpu_us;       /* its own CPU time and its waited-for processes', since it started */
    uint32_t len;
    /* 1: it serves another request of its class: one byte follows the frame on its pipe to
     * the zygote, 1 once it is ready for it (its model and options reset), 0 when it is not
     * after all. */
    uint32_t reusable;
    uint32_t seq;         /* the request's (struct zygote_request) */
    uint32_t pad;
};

/* ---- worker.c: small helpers ---- */
double worker_now_ms(void); /* the monotonic clock */
void worker_log(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
/* Reads exactly len bytes from fd before `deadline` (worker_now_ms; 0 = none): 0, -1 at end
 * of stream or on an error, -2 on timeout. (Without a deadline: util/io.h io_read_exact.) */
int worker_read_until(int fd, void *buf, size_t len, double deadline);
void worker_copy_str(char *dst, size_t len, const char *src);
int worker_parse_u64(const char *s, uint64_t *out);
/* util/file.h's file_read of at most WORKER_MAX_GEOMETRY_BYTES, with a message naming the file.
 * Returns 0 or -1. */
int worker_read_file(const char *path, char **buf, size_t *len, char *err, size_t errlen);

/* ---- worker_ops.c: answers ---- */
/* A failed answer (new reference) with its cause; `id` (borrowed, may be NULL) is copied. */
json_t *worker_failed_cause(const json_t *id, const char *cause, const char *reason);
/* A refusal of the request itself: cause "parameters". */
json_t *worker_failed(const json_t *id, const char *reason);
/* One request line → its answer (new reference; NULL when out of memory). */
json_t *worker_handle_line(struct worker *w, const char *line, size_t len);

/* The request's geometry, shipped content stored: NULL with *path and *sha set (sha may be
 * NULL), or the failed answer (new reference). */
json_t *worker_request_geometry(struct worker *w, json_t *geo, const json_t *id,
                                const char **path, const char **sha);

/* ---- worker_inspect.c: what the mesher sees in a geometry ---- */
/* The inspect request: loads the geometry as mesh does (it stays loaded) and answers what the
 * adapter's inspect hook saw, or "unsupported". */
json_t *worker_op_inspect(struct worker *w, json_t *req, const json_t *id);
/* In the geometry's process, right after a successful load: the adapter's inspection as JSON
 * text into buf (an {"error": ...} object when it failed, "" when it has no hook). */
void worker_inspect_loaded(void *handle, char *buf, size_t len);
#define WORKER_INSPECTION_MAX (32u * 1024)

/* ---- worker_geometry.c ---- */
int geometry_get(struct worker *w, const char *path, const char *sha, uint64_t memory_limit,
                 struct worker_geometry **out, char *err, size_t errlen, const char **cause);
void geometry_drop(struct worker *w, size_t i);
int shipped_path(const struct worker *w, const char *sha, const char *path, char *buf,
                 size_t len);
int geometry_receive(struct worker *w, const char *path, const char *sha, const char *b64,
                     size_t b64len, char *dst, size_t dstlen, char *err, size_t errlen);
/* Drops every geometry, removes the shipped copies and the scratch folder. */
void worker_scratch_remove(struct worker *w);

/* ---- worker_zygote.c: the geometry's process ---- */
int zygote_start(struct worker *w, struct worker_geometry *g, uint64_t memory_limit,
                 char *err, size_t errlen, const char **cause);
void zygote_stop(struct worker_geometry *g);
/* The name (comm) of a geometry process once it has its geometry, and of its children. */
#define GEOMETRY_PROCESS_NAME "mt-geometry"
/* The geometry process started ahead (one per worker): started when there is none, ended at
 * the worker's end. */
void zygote_spare_start(struct worker *w);
void zygote_spare_stop(void);
/* main() of a worker started with --geometry-process. */
int geometry_process_main(int argc, char **argv);
/* The zygote's statm, opened before its sandbox; read by the evaluation children too. */
extern int zygote_statm;

/* ---- worker_prefault.c: the pages a parked evaluation child makes present ---- */
/* In the geometry's process: where its heap starts (first thing in main), then after its load
 * and before its first fork the allocator's settings and heap reserve, and the table of its
 * mappings. */
void prefault_heap_start(void);
void prefault_heap_reserve(void);
void prefault_init(void);
/* In the zygote, at each fork of a parked child: whether that child learns (it then touches
 * nothing ahead, and reports its pages after its answer). */
int prefault_learning(void);
/* In the parked child that does not learn: makes the learned pages present, until its request
 * shows up on request_fd. */
void prefault_touch(int request_fd);
/* In a learning child after its answer: its pages' classes on fd. */
void prefault_learn_report(int fd);
/* In the zygote: one learning child's report read from fd and merged. 0 or -1. */
int prefault_learn_receive(int fd);

/* ---- worker_eval.c: one evaluation ---- */
/* In the evaluation child, before it has its request: process group, no new processes.
 * Returns 0, or -1 with a message (which evaluation_child then answers). */
int evaluation_prepare(char *err, size_t errlen);
/* In the geometry's process, once, after its sandbox and before its load (the evaluation
 * children share what it allocates): builds the filter evaluation_prepare installs. */
void evaluation_filter_prepare(void);
/* In the evaluation child: meshes, scores, answers on answer_fd (struct eval_frame) and tells
 * the zygote on fd; a non-NULL
 * prepare_err is answered as the failure instead. `served` is how many evaluations this child
 * answered before. Flags: */
#define EVAL_LEARN 1     /* its pages follow the answer (prefault_learn_report) */
#define EVAL_AWAIT_END 2 /* once answered it waits for the zygote's SIGKILL instead of exiting */
#define EVAL_REUSE 4     /* the request has a reuse class: the child may offer to serve another */
/* Returns 1 when it answered and is ready for another request of the class (it wrote the
 * ready byte); else it never returns: it waits for its end (EVAL_AWAIT_END) or exits. */
int evaluation_child(void *handle, const char *blob, size_t len, int fd, int answer_fd,
                     uint32_t seq, const char *prepare_err, int flags, unsigned served);
/* An evaluation child serves at most this many requests before it is recycled. */
#define EVAL_REUSE_MAX 64
/* In the worker: disables reuse (every evaluation in a fresh child): --fresh-children. */
extern int worker_fresh_children;
/* User + system time of a struct rusage, in microseconds. */
int64_t rusage_cpu_us(const struct rusage *ru);
json_t *evaluation_run(struct worker_geometry *g, json_t *blob_json, unsigned timeout_ms,
                       uint64_t memory_limit, int *zygote_lost);
/* The failed answer of a call the sandbox refused (sandbox_refused()). New reference. */
json_t *worker_refused_answer(const char *what);
int worker_signal_is_crash(int sig);
void worker_memory_of_fd(int fd, uint64_t *vm, uint64_t *rss);
void worker_memory_of(pid_t pid, uint64_t *vm, uint64_t *rss);

#endif
