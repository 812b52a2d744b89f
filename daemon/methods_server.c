/* methods_server.c: the methods about the server itself — auth, server.info, adapters.list
 * (methods_int.h). */
#include "methods_int.h"

#include <stdlib.h>
#include <string.h>

#include "adapters_config.h"
#include "config.h"
#include "pool.h"
#include "scheduler.h"
#include "store.h"

json_t *methods_adapters_json(const struct methods *m)
{
    static const struct methods_field fields[] = {
        {"version", "version"},     {"parameters", "parameters"},
        {"formats", "formats"},     {"script_check", "script_check"},
        {"recommended", "recommended"}, {"starts", "starts"}, {NULL, NULL}};
    json_t *list = sched_adapters_json(m->sched), *o = json_object(), *a;
    size_t i;
    if (!list || !o)
        goto oom;
    json_array_foreach(list, i, a) {
        const char *name = json_string_value(json_object_get(a, "name"));
        json_t *d;
        if (!name || !json_object_get(a, "version") || !json_object_get(a, "parameters"))
            continue; /* not a usable description */
        d = json_object();
        /* json_object_set_new releases d when it fails. */
        if (!d || json_object_set_new(o, name, d) < 0 || methods_copy_fields(d, a, fields) < 0)
            goto oom;
    }
    json_decref(list);
    return o;
oom:
    json_decref(list);
    json_decref(o);
    return NULL;
}

static int m_auth(struct methods *m, struct conn *c, const json_t *p, json_t **res,
                  struct rpc_error *e)
{
    static const char *const known[] = {"token", NULL};
    const char *token = NULL;
    if (rpc_check_fields(p, "params", known, e) < 0 ||
        rpc_get_string(p, "params", "token", RPC_OPTIONAL, &token, e) < 0)
        return -1;
    if (conn_needs_auth(c)) {
        const char *want = m->cfg->token ? m->cfg->token : "";
        size_t i, n = strlen(want), tn = token ? strlen(token) : 0;
        unsigned char diff = (unsigned char)(n != tn);
        /* Constant time in the token's content: every byte of the expected token is looked at
         * whatever the given one is. */
        for (i = 0; i < n; i++)
            diff |= (unsigned char)(want[i] ^ (i < tn ? token[i] : 0));
        if (diff) {
            conn_close_after_write(c);
            return rpc_error_set(e, RPC_UNAUTHORIZED, "params.token", "params.token: token "
                                                                      "mismatch");
        }
        conn_set_authenticated(c);
    }
    *res = json_pack("{s:b}", "authenticated", 1);
    return 0;
}

/* How many jobs are in each state (new reference), or NULL with e set: one query, whatever
 * the number of jobs (a request any client may repeat must not cost the loop more). */
static json_t *job_counts(struct methods *m, struct rpc_error *e)
{
    static const char *const states[] = {"queued", "running", "done", "failed", "cancelled"};
    enum { NSTATES = sizeof(states) / sizeof(states[0]) };
    int64_t counts[NSTATES];
    char err[256] = "";
    json_t *o;
    size_t i;
    if (store_job_counts(m->store, states, NSTATES, counts, err, sizeof err) != 0) {
        methods_store_error(e, "counting jobs", err);
        return NULL;
    }
    if (!(o = json_object()))
        return methods_oom(e), NULL;
    for (i = 0; i < NSTATES; i++) {
        if (json_object_set_new(o, states[i], json_integer((json_int_t)counts[i])) < 0) {
            json_decref(o);
            return methods_oom(e), NULL;
        }
    }
    return o;
}

static int m_server_info(struct methods *m, struct conn *c, const json_t *p, json_t **res,
                         struct rpc_error *e)
{
    static const char *const known[] = {NULL};
    const struct daemon_limits *l = &m->cfg->limits;
    json_t *names, *ads, *a, *jobs;
    size_t i, busy = 0, total = pool_worker_count(m->pool);
    (void)c;
    if (rpc_check_fields(p, "params", known, e) < 0)
        return -1;
    if (!(jobs = job_counts(m, e)))
        return -1;
    names = json_array();
    ads = sched_adapters_json(m->sched);
    json_array_foreach(ads, i, a) {
        if (!names || json_array_append(names, json_object_get(a, "name")) < 0) {
            json_decref(names);
            names = NULL;
            break;
        }
    }
    json_decref(ads);
    for (i = 0; i < total; i++) {
        struct pool_worker_info wi;
        if (pool_worker_info(m->pool, i, &wi) == 0)
            busy += wi.busy != 0;
    }
    /* "o" steals names, jobs and the stats also when json_pack fails. */
    *res = json_pack(
        "{s:s, s:s, s:i, s:f, s:o, s:o, s:{s:I, s:I}, s:o, s:{s:I, s:I, s:I, s:I, s:I, s:I, s:I,"
        " s:I, s:I}, s:b}",
        "name", "meshtuned", "version", MESHTUNED_VERSION, "protocol", 1, "uptime_s",
        (double)(uv_now(m->loop) - m->started_ms) / 1000.0, "adapters", names, "jobs", jobs,
        "workers", "total", (json_int_t)total, "busy", (json_int_t)busy, "scheduler",
        sched_stats(m->sched), "limits", "max_line", (json_int_t)l->max_line, "max_geometry",
        (json_int_t)l->max_geometry, "max_connections", (json_int_t)l->max_connections,
        "max_queued_jobs", (json_int_t)l->max_queued_jobs, "max_jobs_per_project",
        (json_int_t)l->max_jobs_per_project, "max_watches", (json_int_t)l->max_watches,
        "max_output", (json_int_t)l->max_output, "max_memory", (json_int_t)l->max_memory,
        "auth_timeout_ms", (json_int_t)l->auth_timeout_ms,
        "shutting_down", m->shutting_down);
    return *res ? 0 : methods_oom(e);
}

static int m_adapters_list(struct methods *m, struct conn *c, const json_t *p, json_t **res,
                           struct rpc_error *e)
{
    static const char *const known[] = {NULL};
    json_t *descs, *out;
    const char *name;
    json_t *d;
    (void)c;
    if (rpc_check_fields(p, "params", known, e) < 0)
        return -1;
    descs = methods_adapters_json(m);
    out = json_array();
    if (!descs || !out)
        goto oom;
    json_object_foreach(descs, name, d) {
        struct rpc_error re;
        json_t *rec = jobspec_recommended(d, &re);
        /* starts: as the worker described them ([] when it has none); what a guided job
         * without "starts" seeds of them depends on its size (proto/PROTOCOL.md). */
        const json_t *starts = json_object_get(d, "starts");
        if (json_array_append_new(out, json_pack("{s:s, s:O, s:O*, s:O*, s:O, s:o*, s:o}",
                                                 "name", name, "version",
                                                 json_object_get(d, "version"), "formats",
                                                 json_object_get(d, "formats"), "script_check",
                                                 json_object_get(d, "script_check"),
                                                 "parameters", json_object_get(d, "parameters"),
                                                 "recommended", rec, "starts",
                                                 starts ? json_incref((json_t *)starts)
                                                        : json_array())) < 0)
            goto oom;
    }
    /* Registry entries that cannot serve, with the reason (a bad field, a worker that cannot
     * start or describe itself): the operator sees them here, not only in the log. */
    for (size_t k = 0; m->adapters && k < m->adapters->n; k++) {
        const struct adapter_entry *ae = &m->adapters->entries[k];
        if (ae->error && json_array_append_new(out, json_pack("{s:s, s:s}", "name", ae->name,
                                                              "error", ae->error)) < 0)
            goto oom;
    }
    json_decref(descs);
    *res = json_pack("{s:o}", "adapters", out);
    return *res ? 0 : methods_oom(e);
oom:
    json_decref(descs);
    json_decref(out);
    return methods_oom(e);
}

const struct method methods_server_table[] = {
    {.name = "auth", .fn = m_auth, .flags = METHOD_BEFORE_AUTH},
    {.name = "server.info", .fn = m_server_info},
    {.name = "adapters.list", .fn = m_adapters_list},
    {.name = NULL},
};
