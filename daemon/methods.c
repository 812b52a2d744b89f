/* methods.c: the JSON-RPC methods (proto/PROTOCOL.md, "Methods") — finding a request's
 * handler among the families (methods_int.h), the auth gate, and the functions the families
 * share. The handlers themselves live in methods_<family>.c. */
#include "methods_int.h"

#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../mesh/metric_json.h"
#include "store.h"

/* ---- shared by the families ---- */

int methods_oom(struct rpc_error *e)
{
    return rpc_error_set(e, RPC_INTERNAL_ERROR, NULL, "out of memory");
}

int methods_store_error(struct rpc_error *e, const char *what, const char *err)
{
    return rpc_error_set(e, RPC_INTERNAL_ERROR, NULL, "%s: %s", what, err);
}

int methods_check_name(const char *name, const char *field, struct rpc_error *e)
{
    char err[256];
    if (!name || store_check_name(name, field, err, sizeof err) == 0)
        return 0;
    return rpc_error_set(e, RPC_INVALID_PARAMS, field, "%s", err);
}

json_t *methods_num_or_null(double v)
{
    return isfinite(v) ? json_real(v) : json_null();
}

void methods_job_metric(const json_t *job, struct metric_settings *ms)
{
    char err[256];
    metric_settings_default(ms);
    /* A stored spec was validated when it was submitted: a failure leaves the defaults. */
    (void)metric_settings_from_json(json_object_get(json_object_get(job, "spec"), "metric"), ms,
                                    err, sizeof err);
    jobspec_sweep_metric(json_object_get(job, "spec"), ms);
}

int methods_load_job(struct methods *m, const json_t *p, int64_t *id, json_t **job,
                     struct rpc_error *e)
{
    json_int_t jid;
    char err[512] = "";
    int rc;
    if (rpc_get_job(p, "params", RPC_REQUIRED, &jid, e) < 0)
        return -1;
    *id = jid;
    rc = store_job_summary(m->store, jid, job, err, sizeof err);
    if (rc == STORE_ENOTFOUND)
        return rpc_error_set(e, RPC_JOB_NOT_FOUND, "params.job", "params.job: no job %" PRId64,
                             *id);
    if (rc != 0)
        return methods_store_error(e, "reading the job", err);
    return 0;
}

int methods_copy_fields(json_t *dst, const json_t *src, const struct methods_field *fields)
{
    for (; fields->to; fields++) {
        json_t *v = json_object_get(src, fields->from);
        if (v && json_object_set(dst, fields->to, v) < 0)
            return -1;
    }
    return 0;
}

/* ---- dispatch ---- */

static const struct method *const families[] = {
    methods_server_table, methods_job_table,     methods_status_table,
    methods_result_table, methods_watch_table,   methods_history_table,
    methods_geometry_table, methods_mesh_table,
};

static const struct method *method_find(const char *name)
{
    size_t i;
    const struct method *t;
    for (i = 0; i < sizeof(families) / sizeof(families[0]); i++)
        for (t = families[i]; t->name; t++)
            if (!strcmp(t->name, name))
                return t;
    return NULL;
}

/* Answers `req` with *res (stolen) as the method's result. */
static int answer(struct conn *c, const struct rpc_request *req, const struct method *t,
                  json_t *res)
{
    size_t n = 0;
    char *line;
    if ((t->flags & METHOD_ANSWER_THEN_DONE) && json_object_get(res, "done")) {
        /* A watch of an ended job: the answer and job.done, in that order. */
        char *done;
        size_t dn = 0;
        line = rpc_result_line(req->id, json_incref(json_object_get(res, "response")), &n);
        done = rpc_notification_line("job.done", json_incref(json_object_get(res, "done")), &dn);
        json_decref(res);
        if (!line || !done) {
            free(line);
            free(done);
            return -1;
        }
        if (req->has_id)
            conn_send_answer(c, req->id, line, n);
        else
            free(line);
        conn_send(c, done, dn);
        return 0;
    }
    line = rpc_result_line(req->id, res, &n);
    if (!line)
        return -1;
    if (req->has_id)
        conn_send_answer(c, req->id, line, n);
    else
        free(line);
    return 0;
}

static int answer_error(struct conn *c, const struct rpc_request *req,
                        const struct rpc_error *e)
{
    size_t n = 0;
    char *line;
    if (!req->has_id)
        return 0; /* a notification gets no answer, not even an error */
    line = rpc_error_line_from(req->id, e, &n);
    if (!line)
        return -1;
    conn_send_answer(c, req->id, line, n);
    return 0;
}

int methods_dispatch(void *data, struct conn *c, const struct rpc_request *req)
{
    struct methods *m = data;
    const struct method *t = method_find(req->method);
    struct rpc_error e;
    const json_t *params = NULL;
    json_t *res = NULL;

    memset(&e, 0, sizeof(e));
    if (!t) {
        rpc_error_set(&e, RPC_METHOD_NOT_FOUND, NULL, "method '%s': unknown method",
                      req->method);
        return answer_error(c, req, &e);
    }
    if (conn_needs_auth(c) && !conn_authenticated(c) && !(t->flags & METHOD_BEFORE_AUTH)) {
        rpc_error_set(&e, RPC_UNAUTHORIZED, NULL,
                      "unauthorized: send auth {\"token\": ...} first");
        return answer_error(c, req, &e);
    }
    if (rpc_params_object(req->params, &params, &e) < 0)
        return answer_error(c, req, &e);
    if (t->later) {
        struct methods_reply *reply = methods_reply_new(c, req);
        if (!reply)
            return -1;
        if (t->later(m, c, params, reply, &e) < 0)
            methods_reply_error(reply, &e);
        return 0;
    }
    if (t->text) {
        /* The result is written into its answer's line, between the envelope's two halves:
         * one buffer, no copy. */
        struct buf line = BUF_INIT;
        char *out;
        size_t n = 0;
        if (buf_reserve(&line, 1024) < 0 || rpc_result_begin(&line, req->id) < 0) {
            buf_free(&line);
            return -1;
        }
        if (t->text(m, c, params, &line, &e) < 0) {
            buf_free(&line);
            return answer_error(c, req, &e);
        }
        if (!req->has_id) {
            buf_free(&line);
            return 0;
        }
        if (rpc_result_end(&line) < 0 || !(out = buf_detach(&line, &n))) {
            buf_free(&line);
            return -1;
        }
        conn_send_answer(c, req->id, out, n);
        return 0;
    }
    if (t->fn(m, c, params, &res, &e) < 0) {
        json_decref(res);
        return answer_error(c, req, &e);
    }
    if (!res) {
        methods_oom(&e);
        return answer_error(c, req, &e);
    }
    return answer(c, req, t, res);
}

static void on_conn_closed(void *data, struct conn *c)
{
    methods_watch_conn_closed(data, c);
}

void methods_free(struct methods *m)
{
    methods_job_cache_free(m->cache);
    m->cache = NULL;
    methods_loaded_free(m);
}

void methods_handlers(struct methods *m, struct server_handlers *h)
{
    h->dispatch = methods_dispatch;
    h->conn_closed = on_conn_closed;
    h->data = m;
}
