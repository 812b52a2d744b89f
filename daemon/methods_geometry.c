/* methods_geometry.c: a geometry loaded by its adapter's worker before the daemon accepts it —
 * geometry.check, and the load job.submit waits for (methods_int.h: methods_inspect) — plus
 * the deferred answers such methods give (methods_reply_*).
 *
 * The load is the worker's `inspect` request (adapters/PROTOCOL.md): the same safety check,
 * sandboxed geometry process and limits as meshing, so what is refused here is what the first
 * evaluation would have refused, and a geometry that loads stays loaded in that worker. The
 * worker's reasons name the daemon's copy of the file; the user reads the name they gave.
 */
#include "methods_int.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../util/sha256.h"
#include "config.h"
#include "eval_cause.h"
#include "pool.h"
#include "scheduler.h"

/* ---- deferred answers ---- */

struct methods_reply {
    struct conn_line *slot; /* NULL: a notification, nothing is sent */
    json_t *id;
};

struct methods_reply *methods_reply_new(struct conn *c, const struct rpc_request *req)
{
    struct methods_reply *r = calloc(1, sizeof(*r));
    if (!r)
        return NULL;
    if (req->has_id && !(r->slot = conn_reserve(c))) {
        free(r);
        return NULL;
    }
    r->id = req->has_id ? json_incref(req->id) : NULL;
    return r;
}

static void reply_send(struct methods_reply *r, char *line, size_t len)
{
    if (r->slot)
        conn_reserved_send(r->slot, r->id, line, len);
    else
        free(line);
    json_decref(r->id);
    free(r);
}

void methods_reply_result(struct methods_reply *r, json_t *result)
{
    size_t n = 0;
    char *line = NULL;
    struct rpc_error e;
    if (result && r->slot)
        line = rpc_result_line(r->id, result, &n);
    else
        json_decref(result);
    if (r->slot && !line) {
        methods_oom(&e);
        methods_reply_error(r, &e);
        return;
    }
    reply_send(r, line, n);
}

void methods_reply_error(struct methods_reply *r, const struct rpc_error *e)
{
    size_t n = 0;
    char *line = r->slot ? rpc_error_line_from(r->id, e, &n) : NULL;
    /* Not even the error line: the place is released, and its connection ends rather than
     * waiting for an answer that never comes (conn_reserved_send). */
    reply_send(r, line, n);
}

/* ---- loading a geometry in its adapter's worker ---- */

/* What a worker saw of the geometries it loaded, by adapter and the bytes' hash: a later load
 * of the very same bytes by the same adapter (an identical resubmission, a check before a
 * submit) takes it instead of a round trip to a worker, which on a loaded machine was the
 * largest wait of a resubmission that meshes nothing. Sound because a load is a function of
 * the bytes: each is a fresh geometry process of the same worker program and mesher (an
 * adapter whose worker answered keeps its workers until the daemon restarts, a registry
 * reload included: daemon/main.c), so what loaded once loads again and is seen the same.
 * Only loads that succeeded are kept (a refusal may have been the machine's, a load that
 * timed out), and the oldest goes first past LOADED_MAX. */
#define LOADED_MAX 64
struct methods_loaded {
    size_t n, next;
    struct loaded_geometry {
        char *adapter;
        char hash[65];
        json_t *inspection;
    } e[LOADED_MAX];
};

static const json_t *loaded_find(const struct methods *m, const char *adapter,
                                 const char *hash)
{
    size_t i;
    for (i = 0; m->loaded && i < m->loaded->n; i++)
        if (!strcmp(m->loaded->e[i].hash, hash) && !strcmp(m->loaded->e[i].adapter, adapter))
            return m->loaded->e[i].inspection;
    return NULL;
}

/* Out of memory: not remembered, the next load asks a worker again. */
static void loaded_add(struct methods *m, const char *adapter, const char *hash,
                       const json_t *inspection)
{
    struct loaded_geometry *g;
    char *name;
    if (loaded_find(m, adapter, hash) ||
        (!m->loaded && !(m->loaded = calloc(1, sizeof(*m->loaded)))))
        return;
    if (!(name = strdup(adapter)))
        return;
    g = &m->loaded->e[m->loaded->next];
    if (m->loaded->n == LOADED_MAX) {
        free(g->adapter);
        json_decref(g->inspection);
    } else {
        m->loaded->n++;
    }
    m->loaded->next = (m->loaded->next + 1) % LOADED_MAX;
    g->adapter = name;
    memcpy(g->hash, hash, sizeof g->hash);
    g->inspection = json_deep_copy(inspection);
}

void methods_loaded_free(struct methods *m)
{
    size_t i;
    for (i = 0; m->loaded && i < m->loaded->n; i++) {
        free(m->loaded->e[i].adapter);
        json_decref(m->loaded->e[i].inspection);
    }
    free(m->loaded);
    m->loaded = NULL;
}

struct inspect_call {
    struct inspect_call *next; /* in m->loading while its worker loads the file */
    struct methods *m;
    methods_inspect_cb *cb;
    void *data;
    char *adapter;
    char hash[65];
    char *name;
    char *path; /* a check's copy of the geometry, removed once loaded; NULL for a submit's */
};

/* Whether another load of the same bytes is still to read their file. */
static int loading_elsewhere(const struct inspect_call *ic)
{
    const struct inspect_call *o;
    for (o = ic->m->loading; o; o = o->next)
        if (o != ic && !strcmp(o->hash, ic->hash))
            return 1;
    return 0;
}

static void inspect_finish(struct inspect_call *ic, const json_t *inspection,
                           const struct rpc_error *e)
{
    struct inspect_call **p;
    int shared = loading_elsewhere(ic);
    for (p = &ic->m->loading; *p; p = &(*p)->next)
        if (*p == ic) {
            *p = ic->next;
            break;
        }
    /* A check creates nothing, so it leaves no file behind (the worker keeps what it loaded
     * in memory); a job of the same bytes writes them again, or keeps them if it has them.
     * Not while another load of them (a check, a job.submit) has its worker still to open
     * the file: the check that ends last removes it (a submit's job keeps it). */
    if (ic->path && ic->m->sched && !shared)
        sched_geometry_release(ic->m->sched, ic->hash, ic->path);
    ic->cb(ic->m, ic->data, inspection, e);
    free(ic->path);
    free(ic->name);
    free(ic->adapter);
    free(ic);
}

static void on_inspected(const struct pool_result *r, void *data)
{
    struct inspect_call *ic = data;
    const char *name = ic->name ? ic->name : "the submitted geometry";
    const char *cause = json_string_value(json_object_get(r->response, "cause"));
    const char *what = json_string_value(json_object_get(r->response, "inspect"));
    char reason[RPC_MESSAGE_MAX];
    struct rpc_error e;

    if (r->status == POOL_OK) {
        const json_t *g = json_object_get(r->response, "geometry");
        int seen = what && !strcmp(what, "ok") && json_is_object(g);
        if (seen && ic->adapter)
            loaded_add(ic->m, ic->adapter, ic->hash, g);
        inspect_finish(ic, seen ? g : NULL, NULL);
        return;
    }
    eval_reason_rename(r->reason ? r->reason : "failed", ic->hash, name, reason, sizeof reason);
    if (r->response && cause && !strcmp(cause, "geometry")) {
        /* The worker's reason names the file it loaded, which is the user's now; the
         * message starts with it whatever the mesher's wording. */
        int named = !strncmp(reason, name, strlen(name));
        rpc_error_set(&e, RPC_INVALID_GEOMETRY, "params.geometry", "%s%s%s", named ? "" : name,
                      named ? "" : ": ", reason);
    } else if (r->response && (!cause || strcmp(cause, "environment") != 0)) {
        /* A worker that does not know the request (an older one, a stand-in): the geometry
         * is accepted as before and its first evaluation loads it. */
        inspect_finish(ic, NULL, NULL);
        return;
    } else if (ic->m->shutting_down) {
        rpc_error_set(&e, RPC_SHUTTING_DOWN, NULL, "the server is shutting down");
    } else {
        rpc_error_set(&e, RPC_INTERNAL_ERROR, NULL, "%s could not be checked: the worker "
                      "loading it failed: %s", name, reason);
    }
    inspect_finish(ic, NULL, &e);
}

/* methods_inspect; `transient`: nothing follows the load (geometry.check), so the file it
 * writes is removed once the worker has answered. */
static void inspect_start(struct methods *m, const char *adapter, const char *format,
                          const void *bytes, size_t len, const char *name, int transient,
                          methods_inspect_cb *cb, void *data)
{
    struct inspect_call *ic = calloc(1, sizeof(*ic));
    char path[4096], err[1024] = "";
    struct rpc_error e;
    const json_t *seen;
    json_t *req;

    if (!ic || (name && !(ic->name = strdup(name)))) {
        free(ic);
        methods_oom(&e);
        cb(m, data, NULL, &e);
        return;
    }
    ic->m = m;
    ic->cb = cb;
    ic->data = data;
    sha256_hex(bytes, len, ic->hash);
    if (!m->pool || !m->sched) {
        /* No workers to ask (a test of the methods alone): accepted as before. */
        inspect_finish(ic, NULL, NULL);
        return;
    }
    if (sched_geometry_file(m->sched, format, bytes, len, path, sizeof path, err,
                            sizeof err) != 0) {
        rpc_error_set(&e, RPC_INTERNAL_ERROR, NULL, "storing the geometry: %s", err);
        inspect_finish(ic, NULL, &e);
        return;
    }
    if (transient && !(ic->path = strdup(path))) {
        /* Removed now rather than left behind. */
        sched_geometry_release(m->sched, ic->hash, path);
        methods_oom(&e);
        inspect_finish(ic, NULL, &e);
        return;
    }
    if ((seen = loaded_find(m, adapter, ic->hash))) {
        inspect_finish(ic, seen, NULL);
        return;
    }
    ic->adapter = strdup(adapter); /* NULL: the load is not remembered */
    ic->next = m->loading;
    m->loading = ic;
    req = json_pack("{s:s, s:{s:s, s:s}}", "op", "inspect", "geometry", "path", path, "sha256",
                    ic->hash);
    /* pool_submit steals req, also when it fails; the callback then never runs. */
    if (pool_submit(m->pool, adapter, req, on_inspected, ic) != 0) {
        rpc_error_set(&e, RPC_INTERNAL_ERROR, NULL, "the adapter %s cannot take the geometry's "
                      "load", adapter);
        inspect_finish(ic, NULL, &e);
    }
}

const char *methods_geometry_name(const json_t *given, const json_t *spec_geometry)
{
    const char *path = json_string_value(json_object_get(given, "path"));
    return path ? path : json_string_value(json_object_get(spec_geometry, "name"));
}

void methods_inspect(struct methods *m, const char *adapter, const char *format,
                     const void *bytes, size_t len, const char *name, methods_inspect_cb *cb,
                     void *data)
{
    inspect_start(m, adapter, format, bytes, len, name, 0, cb, data);
}

/* ---- geometry.check ---- */

static void on_checked(struct methods *m, void *data, const json_t *inspection,
                       const struct rpc_error *e)
{
    struct methods_reply *reply = data;
    (void)m;
    if (e)
        methods_reply_error(reply, e);
    else if (inspection)
        methods_reply_result(reply, json_pack("{s:s, s:O}", "inspect", "ok", "geometry",
                                              inspection));
    else
        methods_reply_result(reply, json_pack("{s:s}", "inspect", "unsupported"));
}

/* params {geometry, adapter?}: the geometry as job.submit takes it (the same checks: its
 * size, its format, the .geo check), then loaded by the adapter's worker. */
static int m_geometry_check(struct methods *m, struct conn *c, const json_t *p,
                            struct methods_reply *reply, struct rpc_error *e)
{
    static const char *const known[] = {"geometry", "adapter", NULL};
    const char *const *dirs = (const char *const *)m->cfg->geometry_dirs;
    struct jobspec_limits lim = {m->cfg->limits.max_geometry, dirs, m->cfg->ngeometry_dirs};
    const char *adapter = NULL, *format, *name;
    struct jobspec js;
    json_t *ads, *spec;
    int rc;
    (void)c;

    if (m->shutting_down)
        return rpc_error_set(e, RPC_SHUTTING_DOWN, NULL, "the server is shutting down");
    if (rpc_check_fields(p, "params", known, e) < 0 ||
        rpc_get_string(p, "params", "adapter", RPC_OPTIONAL, &adapter, e) < 0)
        return -1;
    if (!json_object_get(p, "geometry"))
        return rpc_error_set(e, RPC_INVALID_PARAMS, "params.geometry",
                             "params.geometry: required");
    if (!(ads = methods_adapters_json(m)))
        return methods_oom(e);
    /* A job spec of this geometry alone: jobspec_validate checks it as job.submit would. */
    spec = json_pack("{s:O}", "geometry", json_object_get(p, "geometry"));
    if (spec && adapter)
        json_object_set_new(spec, "adapter", json_string(adapter));
    rc = spec ? jobspec_validate(spec, ads, &lim, &js, e) : methods_oom(e);
    json_decref(spec);
    json_decref(ads);
    if (rc < 0)
        return -1;
    adapter = json_string_value(json_object_get(js.spec, "adapter"));
    format = jobspec_geometry_file_format(json_object_get(js.spec, "geometry"));
    name = methods_geometry_name(json_object_get(p, "geometry"),
                                 json_object_get(js.spec, "geometry"));
    inspect_start(m, adapter, format, js.geometry, js.geometry_len, name, 1, on_checked, reply);
    jobspec_free(&js);
    return 0;
}

const struct method methods_geometry_table[] = {
    {"geometry.check", NULL, NULL, 0, m_geometry_check},
    {NULL, NULL, NULL, 0, NULL},
};
