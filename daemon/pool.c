/* pool.c: N worker processes per adapter, requests served in submission order per adapter with
 * one in flight per worker, and the callbacks that tell the caller what became of each. Not a
 * scheduler, and not the life of a worker process (daemon/pool_worker.c): this file owns the
 * adapters, their queues and the pool's shutdown.
 */
#define _GNU_SOURCE /* cpu_set_t, sched_getaffinity */
#include "pool.h"

#include <errno.h>
#include <fcntl.h>
#include <sched.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../util/base64.h"
#include "../util/file.h"
#include "../util/io.h"
#include "pool_worker.h"

#define POOL_DEFAULT_MAX_LINE (1u << 20)
#define POOL_DEFAULT_KILL_GRACE_MS 2000
#define POOL_DEFAULT_DRAIN_MS 1000
#define POOL_DEFAULT_RESTART_BASE_MS 100
#define POOL_DEFAULT_RESTART_MAX_MS 30000

struct pool_adapter {
    struct pool *pool;
    char *name;
    char **argv;
    struct pool_worker_config cfg; /* what its workers borrow */
    unsigned nworkers;
    struct pool_worker *workers;
    struct pool_request *queue_head, *queue_tail;
    size_t queued;
    char start_error[POOL_REASON]; /* why the last start failed; "" once a worker runs */
    int ship_geometry;             /* adapters_config's ship_geometry */
    struct pool_options opt;       /* the pool's, with max_line raised when shipping */
    int retired;                   /* pool_retire(): invisible, its workers stopping */
};

/* ---- requests ---- */

static void request_free(struct pool_request *req)
{
    json_decref(req->request);
    free(req->output);
    free(req->line);
    json_decref(req->caller_id);
    free(req);
}

/* Calls the request's callback and frees it. The caller has already unlinked `req` from every
 * list and worker, so the callback may submit, or close the pool, freely. */
static void request_finish(struct pool_request *req, enum pool_status status, json_t *response,
                           const char *reason)
{
    struct pool_result res = {
        .status = status,
        .response = response,
        .reason = reason,
        .worker = req->worker[0] ? req->worker : NULL,
    };
    req->cb(&res, req->data);
    request_free(req);
}

static void list_append(struct pool_request **head, struct pool_request **tail,
                        struct pool_request *req)
{
    req->next = NULL;
    if (*tail)
        (*tail)->next = req;
    else
        *head = req;
    *tail = req;
}

/* Pops the head each time, so a callback that closes the pool (which drains this list itself)
 * leaves nothing for the rest of the loop. */
static void deliver_deferred(struct pool *pool)
{
    struct pool_request *req;
    while ((req = pool->deferred_head)) {
        pool->deferred_head = req->next;
        if (!pool->deferred_head)
            pool->deferred_tail = NULL;
        request_finish(req, POOL_FAILED, NULL, req->reason);
    }
}

static void on_deliver(uv_timer_t *t)
{
    deliver_deferred(t->data);
}

/* A failure decided where the callback must not run yet (inside pool_submit): delivered from
 * the loop. */
static void defer_failure(struct pool *pool, struct pool_request *req, const char *reason)
{
    snprintf(req->reason, sizeof req->reason, "%s", reason);
    list_append(&pool->deferred_head, &pool->deferred_tail, req);
    if (!pool->closing)
        uv_timer_start(&pool->deliver, on_deliver, 0, 0);
}

static struct pool_request *queue_pop(struct pool_adapter *ad)
{
    struct pool_request *req = ad->queue_head;
    if (req) {
        ad->queue_head = req->next;
        if (!ad->queue_head)
            ad->queue_tail = NULL;
        ad->queued--;
        req->next = NULL;
    }
    return req;
}

static int adapter_has_live_worker(const struct pool_adapter *ad)
{
    for (unsigned i = 0; i < ad->nworkers; i++)
        if (pool_worker_live(&ad->workers[i]))
            return 1;
    return 0;
}

/* While no worker of the adapter runs and the last start failed, waiting is pointless: the
 * queue fails now with the start error, and so do new submissions until a start succeeds. */
static void adapter_fail_queue_if_dead(struct pool_adapter *ad)
{
    if (!ad->start_error[0] || adapter_has_live_worker(ad))
        return;
    struct pool_request *req;
    while ((req = queue_pop(ad)))
        defer_failure(ad->pool, req, ad->start_error);
}

/* ---- geometry shipping (adapters/PROTOCOL.md, "Geometry without a shared file system") ----
 *
 * For an adapter with ship_geometry, a `mesh` request whose geometry is {path, sha256} gets
 * geometry.content_base64 added the first time it goes to a worker process that has not been
 * sent that sha256 (the pool remembers per process, pool_worker_has_geometry; a restarted
 * worker starts with nothing). The request is encoded when it is sent, not when submitted,
 * because only then is the worker known. The file is read here, on the loop: it is bounded
 * (ADAPTERS_CONFIG_SHIP_MAX_GEOMETRY) and read once per worker process and geometry. This is
 * the one place the pool looks inside a request; it needs only "geometry". */

/* The file's bytes as base64, bounded by ADAPTERS_CONFIG_SHIP_MAX_GEOMETRY. */
static char *geometry_base64(const char *path, size_t *outlen, char *err, size_t errlen)
{
    char *buf, *b64 = NULL;
    size_t n;
    int rc = file_read(path, ADAPTERS_CONFIG_SHIP_MAX_GEOMETRY, &buf, &n);

    if (rc == -EFBIG)
        snprintf(err, errlen, "cannot ship geometry %s to the worker: larger than %u MiB", path,
                 ADAPTERS_CONFIG_SHIP_MAX_GEOMETRY >> 20);
    else if (rc < 0)
        snprintf(err, errlen, "cannot ship geometry %s to the worker: %s", path, strerror(-rc));
    else if (!(b64 = base64_encode(buf, n, outlen)))
        snprintf(err, errlen, "cannot ship geometry %s to the worker: out of memory", path);
    free(buf);
    return b64;
}

/* The mesh a shipping worker sent back inline ("mesh_base64") goes where the request asked
 * ("output.path"), and leaves the answer, which then reads as a local worker's. A mesh that
 * cannot be written fails the request with the reason, as the worker would. */
static const char *response_write_mesh(struct pool_request *req, json_t *response, char *err,
                                       size_t errlen)
{
    json_t *b64 = json_object_get(response, "mesh_base64");
    if (!req->output || !b64)
        return NULL;
    size_t n = json_string_length(b64);
    unsigned char *bytes = malloc(n / 4 * 3 + 1);
    ssize_t len = bytes ? base64_decode(json_string_value(b64), n, bytes, NULL) : -1;
    const char *bad = NULL;
    int rc;
    if (!bytes)
        bad = "out of memory";
    else if (len < 0)
        bad = "invalid base64 from the worker";
    else if ((rc = io_write_file(req->output, bytes, (size_t)len, O_TRUNC, 0666)) < 0)
        bad = strerror(-rc);
    free(bytes);
    json_object_del(response, "mesh_base64");
    if (!bad)
        return NULL;
    snprintf(err, errlen, "cannot write the mesh: %s: %s", req->output, bad);
    unlink(req->output);
    return err;
}

/* Sets req's line to `j` as one protocol line, compact JSON and "\n". Returns 0, or -1 when out
 * of memory (the old line stays). */
static int request_set_line(struct pool_request *req, const json_t *j)
{
    char *s = json_dumps(j, JSON_COMPACT);
    size_t len = s ? strlen(s) : 0;
    char *line = s ? realloc(s, len + 2) : NULL;
    if (!line) {
        free(s);
        return -1;
    }
    line[len] = '\n';
    line[len + 1] = '\0';
    free(req->line);
    req->line = line;
    req->len = len + 1;
    return 0;
}

/* Notes what a shipping adapter's request needs; called at submit. */
static void request_note_geometry(struct pool_adapter *ad, struct pool_request *req,
                                  json_t *request)
{
    const char *op = json_string_value(json_object_get(request, "op"));
    json_t *geo = json_object_get(request, "geometry");
    json_t *out = json_object_get(request, "output");
    const char *output = json_string_value(json_object_get(out, "path"));
    if (ad->ship_geometry && op && !strcmp(op, "mesh") && output &&
        !json_object_get(out, "inline") && (req->output = strdup(output))) {
        /* The worker's files are not ours: ask for the mesh in the answer. The line was
         * encoded already, so it is encoded again with "inline". */
        json_object_set_new(out, "inline", json_true());
        if (request_set_line(req, request) != 0) {
            free(req->output); /* out of memory: the worker writes the file itself */
            req->output = NULL;
        }
    }
    const char *sha = json_string_value(json_object_get(geo, "sha256"));
    if (!ad->ship_geometry || !op || (strcmp(op, "mesh") != 0 && strcmp(op, "inspect") != 0) ||
        !sha || strlen(sha) != 64 ||
        !json_string_value(json_object_get(geo, "path")) ||
        json_object_get(geo, "content_base64"))
        return;
    memcpy(req->ship_sha, sha, 65);
    req->request = json_incref(request);
}

/* Re-encodes req's line with the geometry's content if worker `w` lacks it. Returns 0, or -1
 * with a reason (the request cannot be sent to anyone). */
static int request_for_worker(struct pool_worker *w, struct pool_request *req, char *err,
                              size_t errlen)
{
    req->shipped = 0;
    if (!req->request || pool_worker_has_geometry(w, req->ship_sha))
        return 0;
    json_t *geo = json_object_get(req->request, "geometry");
    size_t n = 0;
    char *b64 = geometry_base64(json_string_value(json_object_get(geo, "path")), &n, err, errlen);
    if (!b64)
        return -1;
    int r = json_object_set_new(geo, "content_base64", json_stringn_nocheck(b64, n));
    free(b64);
    r = r == 0 ? request_set_line(req, req->request) : -1;
    json_object_del(geo, "content_base64"); /* the bytes live in the line only */
    if (r != 0) {
        snprintf(err, errlen, "cannot ship geometry to the worker: out of memory");
        return -1;
    }
    req->shipped = 1;
    return 0;
}

/* Sends `req` to idle worker `w`, shipping its geometry if needed. On -1 the request has been
 * failed (delivered later) and the worker is still idle. */
static int adapter_send(struct pool_adapter *ad, struct pool_worker *w, struct pool_request *req)
{
    char err[POOL_REASON];
    if (request_for_worker(w, req, err, sizeof err) != 0) {
        defer_failure(ad->pool, req, err);
        return -1;
    }
    pool_worker_send(w, req);
    return 0;
}

/* ---- what the workers tell us ---- */

static void on_worker_finish(struct pool_worker *w, struct pool_request *req,
                             enum pool_status status, json_t *response, const char *reason)
{
    /* The worker answered a request that carried the content: it has it now, unless its
     * answer says the content itself was refused ("geometry content: ..."). */
    if (req->shipped && response && !(reason && !strncmp(reason, "geometry content:", 17)))
        pool_worker_add_geometry(w, req->ship_sha); /* out of memory: ships again next time */
    char err[POOL_REASON];
    const char *bad = status == POOL_OK ? response_write_mesh(req, response, err, sizeof err)
                                        : NULL;
    if (bad) {
        /* Reported like the worker's own "cannot write the mesh": an answer with a reason. */
        json_object_set_new(response, "status", json_string("failed"));
        json_object_set_new(response, "reason", json_string(bad));
        status = POOL_FAILED;
        reason = bad;
    }
    request_finish(req, status, response, reason);
}

/* Never calls user code: pool_worker_init() may call it from inside pool_add(). */
static void on_worker_idle(struct pool_worker *w)
{
    struct pool_adapter *ad = w->data;
    ad->start_error[0] = '\0';
    if (ad->pool->closing)
        return;
    struct pool_request *req;
    while (pool_worker_room(w) && (req = queue_pop(ad)))
        adapter_send(ad, w, req); /* a failure is delivered later */
}

/* Back at the head of the adapter's queue: it was next, and it never ran. */
static void on_worker_requeue(struct pool_worker *w, struct pool_request *req)
{
    struct pool_adapter *ad = w->data;
    if (ad->pool->closing || ad->retired) {
        request_finish(req, POOL_FAILED, NULL, ad->retired ? "adapter removed" : "pool closed");
        return;
    }
    req->next = ad->queue_head;
    ad->queue_head = req;
    if (!ad->queue_tail)
        ad->queue_tail = req;
    ad->queued++;
    for (unsigned i = 0; ad->queue_head && i < ad->nworkers; i++)
        if (pool_worker_room(&ad->workers[i]))
            on_worker_idle(&ad->workers[i]);
    adapter_fail_queue_if_dead(ad);
}

static void on_worker_down(struct pool_worker *w, const char *start_error)
{
    struct pool_adapter *ad = w->data;
    if (start_error)
        snprintf(ad->start_error, sizeof ad->start_error, "%s", start_error);
    adapter_fail_queue_if_dead(ad);
}

static void pool_finish_close(struct pool *pool)
{
    /* Every handle is closed: nothing can call back into the pool any more. */
    for (size_t i = 0; i < pool->nadapters; i++) {
        struct pool_adapter *ad = pool->adapters[i];
        for (unsigned k = 0; k < ad->nworkers; k++)
            pool_worker_free(&ad->workers[k]);
        free(ad->workers);
        adapters_config_argv_free(ad->argv);
        free(ad->name);
        free(ad);
    }
    free(pool->adapters);
    pool->adapters = NULL;
    pool->nadapters = 0;
    if (pool->close_cb)
        pool->close_cb(pool);
}

/* `open_handles` counts the deliver timer and each worker that has not reported `closed`. */
static void pool_unref(struct pool *pool)
{
    if (--pool->open_handles == 0 && pool->closing)
        pool_finish_close(pool);
}

static void on_worker_closed(struct pool_worker *w)
{
    struct pool_adapter *ad = w->data;
    pool_unref(ad->pool);
}

static void on_deliver_closed(uv_handle_t *h)
{
    pool_unref(h->data);
}

static const struct pool_worker_owner pool_owner = {
    .finish = on_worker_finish,
    .idle = on_worker_idle,
    .requeue = on_worker_requeue,
    .down = on_worker_down,
    .closed = on_worker_closed,
};

/* ---- public ---- */

int pool_init(struct pool *pool, uv_loop_t *loop, const struct pool_options *opt)
{
    memset(pool, 0, sizeof *pool);
    pool->loop = loop;
    if (opt)
        pool->opt = *opt;
    struct pool_options *o = &pool->opt;
    if (!o->max_line)
        o->max_line = POOL_DEFAULT_MAX_LINE;
    if (!o->kill_grace_ms)
        o->kill_grace_ms = POOL_DEFAULT_KILL_GRACE_MS;
    if (!o->timeout_grace_ms)
        o->timeout_grace_ms = ADAPTERS_CONFIG_POOL_GRACE_MS;
    if (!o->drain_ms)
        o->drain_ms = POOL_DEFAULT_DRAIN_MS;
    if (!o->restart_base_ms)
        o->restart_base_ms = POOL_DEFAULT_RESTART_BASE_MS;
    if (!o->restart_max_ms)
        o->restart_max_ms = POOL_DEFAULT_RESTART_MAX_MS;
    pool->next_id = 1;
    signal(SIGPIPE, SIG_IGN);
    int r = uv_timer_init(loop, &pool->deliver);
    if (r < 0)
        return r;
    pool->deliver.data = pool;
    pool->open_handles = 1;
    return 0;
}

static struct pool_adapter *pool_find(const struct pool *pool, const char *name)
{
    for (size_t i = 0; i < pool->nadapters; i++)
        if (!pool->adapters[i]->retired && strcmp(pool->adapters[i]->name, name) == 0)
            return pool->adapters[i];
    return NULL;
}

int pool_retire(struct pool *pool, const char *name)
{
    struct pool_adapter *ad = pool_find(pool, name);
    struct pool_request *req;
    if (!ad)
        return UV_ENOENT;
    /* Kept in the list until pool_close frees everything: its workers still call back. */
    ad->retired = 1;
    while ((req = queue_pop(ad)))
        defer_failure(pool, req, "adapter removed");
    for (unsigned k = 0; k < ad->nworkers; k++) {
        if ((req = pool_worker_withdraw(&ad->workers[k])))
            defer_failure(pool, req, "adapter removed");
        pool_worker_stop(&ad->workers[k]);
    }
    return 0;
}

/* The CPU worker i of n gets when the adapter spreads its workers (adapter_entry.spread_cpus):
 * the i-th of the CPUs this thread may run on, or -1 (unpinned) when there are fewer than n of
 * them, or when n is 1: a lone worker has no other worker to be stacked with, and a pin would
 * only keep it off a free CPU. */
static int worker_cpu(unsigned i, unsigned n)
{
    cpu_set_t allowed;
    unsigned seen = 0;
    if (n < 2 || sched_getaffinity(0, sizeof allowed, &allowed) != 0 ||
        (unsigned)CPU_COUNT(&allowed) < n)
        return -1;
    for (int cpu = 0; cpu < CPU_SETSIZE; cpu++)
        if (CPU_ISSET(cpu, &allowed) && seen++ == i)
            return cpu;
    return -1;
}

int pool_add(struct pool *pool, const struct adapter_entry *e, char *err, size_t errlen)
{
    if (pool->closing) {
        snprintf(err, errlen, "pool is closing");
        return UV_ECANCELED;
    }
    if (!e || !e->name || !e->executable || e->instances < 1) {
        snprintf(err, errlen, "adapter needs a name, an executable and at least one instance");
        return UV_EINVAL;
    }
    if (pool_find(pool, e->name)) {
        snprintf(err, errlen, "adapter \"%s\" is already in the pool", e->name);
        return UV_EEXIST;
    }
    struct pool_adapter *ad = calloc(1, sizeof *ad);
    struct pool_adapter **list = realloc(pool->adapters, (pool->nadapters + 1) * sizeof *list);
    if (list)
        pool->adapters = list;
    if (!ad || !list || !(ad->name = strdup(e->name)) || !(ad->argv = adapters_config_argv(e)) ||
        !(ad->workers = calloc(e->instances, sizeof *ad->workers))) {
        if (ad) {
            adapters_config_argv_free(ad->argv);
            free(ad->name);
        }
        free(ad);
        snprintf(err, errlen, "out of memory adding adapter \"%s\"", e->name);
        return UV_ENOMEM;
    }
    ad->pool = pool;
    ad->nworkers = e->instances;
    ad->ship_geometry = e->ship_geometry;
    ad->opt = pool->opt;
    if (ad->ship_geometry && ad->opt.max_line < ADAPTERS_CONFIG_SHIP_MAX_LINE)
        ad->opt.max_line = ADAPTERS_CONFIG_SHIP_MAX_LINE; /* answers carry meshes inline */
    ad->cfg = (struct pool_worker_config){
        .loop = pool->loop,
        .opt = &ad->opt,
        .argv = ad->argv,
        .timeout_ms = e->timeout_ms ? e->timeout_ms : ADAPTERS_CONFIG_DEFAULT_TIMEOUT_MS,
        .load_timeout_ms = e->load_timeout_ms,
        .own_session = e->nlauncher > 0 || e->own_sessions,
        .owner = &pool_owner,
    };
    pool->adapters[pool->nadapters++] = ad;

    for (unsigned i = 0; i < ad->nworkers; i++) {
        char name[64];
        snprintf(name, sizeof name, "%s#%u", ad->name, i);
        pool->open_handles++;
        pool_worker_init(&ad->workers[i], name, &ad->cfg,
                         e->spread_cpus ? worker_cpu(i, ad->nworkers) : -1, ad);
        if (ad->workers[i].start_error[0])
            snprintf(ad->start_error, sizeof ad->start_error, "%s", ad->workers[i].start_error);
    }
    return 0;
}

int pool_submit(struct pool *pool, const char *adapter, json_t *request, pool_done_cb *cb,
                void *data)
{
    int r = 0;
    struct pool_request *req = NULL;
    json_t *id = NULL;

    if (!request || !json_is_object(request) || !cb || !adapter) {
        r = UV_EINVAL;
        goto out;
    }
    if (pool->closing) {
        r = UV_ECANCELED;
        goto out;
    }
    struct pool_adapter *ad = pool_find(pool, adapter);
    if (!ad) {
        r = UV_ENOENT;
        goto out;
    }
    req = calloc(1, sizeof *req);
    id = json_integer((json_int_t)pool->next_id);
    if (!req || !id) {
        r = UV_ENOMEM;
        goto out;
    }
    req->id = pool->next_id++;
    req->cb = cb;
    req->data = data;
    req->caller_id = json_incref(json_object_get(request, "id"));
    r = json_object_set_new(request, "id", id);
    id = NULL; /* stolen, even on failure */
    if (r != 0) {
        r = UV_ENOMEM;
        goto out;
    }
    if (request_set_line(req, request) != 0) {
        r = UV_ENOMEM;
        goto out;
    }
    request_note_geometry(ad, req, request);

    if (ad->start_error[0] && !adapter_has_live_worker(ad)) {
        defer_failure(pool, req, ad->start_error);
        req = NULL;
        goto out;
    }
    /* An idle worker first; else one whose request in flight it can follow (daemon/
     * pool_worker.c). */
    for (int pass = 0; pass < 2; pass++) {
        for (unsigned i = 0; !ad->queue_head && i < ad->nworkers; i++) {
            if (pass ? pool_worker_room(&ad->workers[i]) : pool_worker_idle(&ad->workers[i])) {
                adapter_send(ad, &ad->workers[i], req); /* a failure is delivered later */
                req = NULL;
                goto out;
            }
        }
    }
    list_append(&ad->queue_head, &ad->queue_tail, req);
    ad->queued++;
    req = NULL;
out:
    if (req)
        request_free(req);
    json_decref(id);
    json_decref(request);
    return r;
}

void pool_close(struct pool *pool, pool_close_cb *cb)
{
    if (pool->closing)
        return;
    pool->closing = 1;
    pool->close_cb = cb;

    /* Queued and deferred requests fail now; their callbacks see a closing pool. */
    for (size_t i = 0; i < pool->nadapters; i++) {
        struct pool_request *req;
        struct pool_adapter *ad = pool->adapters[i];
        for (unsigned k = 0; k <= ad->nworkers; k++) {
            /* The adapter's queue, then what waits behind each worker's request. */
            while ((req = k == 0 ? queue_pop(ad) : pool_worker_withdraw(&ad->workers[k - 1]))) {
                snprintf(req->reason, sizeof req->reason, "pool closed");
                list_append(&pool->deferred_head, &pool->deferred_tail, req);
            }
        }
    }
    uv_timer_stop(&pool->deliver);
    deliver_deferred(pool);

    for (size_t i = 0; i < pool->nadapters; i++)
        for (unsigned k = 0; k < pool->adapters[i]->nworkers; k++)
            pool_worker_stop(&pool->adapters[i]->workers[k]);
    uv_close((uv_handle_t *)&pool->deliver, on_deliver_closed);
}

size_t pool_worker_count(const struct pool *pool)
{
    size_t n = 0;
    for (size_t i = 0; i < pool->nadapters; i++)
        n += pool->adapters[i]->retired ? 0 : pool->adapters[i]->nworkers;
    return n;
}

int pool_worker_info(const struct pool *pool, size_t i, struct pool_worker_info *out)
{
    for (size_t a = 0; a < pool->nadapters; a++) {
        if (pool->adapters[a]->retired)
            continue;
        if (i < pool->adapters[a]->nworkers) {
            pool_worker_info_get(&pool->adapters[a]->workers[i], out);
            return 0;
        }
        i -= pool->adapters[a]->nworkers;
    }
    return UV_EINVAL;
}

json_t *pool_stats(const struct pool *pool)
{
    json_t *adapters = json_array();
    if (!adapters)
        return NULL;
    for (size_t a = 0; a < pool->nadapters; a++) {
        const struct pool_adapter *ad = pool->adapters[a];
        if (ad->retired)
            continue;
        json_t *workers = json_array();
        for (unsigned k = 0; workers && k < ad->nworkers; k++) {
            struct pool_worker_info in;
            pool_worker_info_get(&ad->workers[k], &in);
            if (json_array_append_new(workers,
                                      json_pack("{s:s, s:i, s:b, s:I, s:I, s:I}", "name", in.name,
                                                "pid", in.pid, "busy", in.busy, "requests",
                                                (json_int_t)in.requests, "failures",
                                                (json_int_t)in.failures, "restarts",
                                                (json_int_t)in.restarts)) != 0) {
                json_decref(workers);
                workers = NULL;
            }
        }
        json_t *o = workers ? json_pack("{s:s, s:I, s:o, s:o}", "name", ad->name, "queued",
                                        (json_int_t)ad->queued, "start_error",
                                        ad->start_error[0] ? json_string(ad->start_error)
                                                           : json_null(),
                                        "workers", workers)
                            : NULL;
        if (!o || json_array_append_new(adapters, o) != 0) {
            json_decref(adapters);
            return NULL;
        }
    }
    return json_pack("{s:o}", "adapters", adapters);
}
