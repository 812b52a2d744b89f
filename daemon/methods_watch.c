/* methods_watch.c: job.watch and job.unwatch — a connection's subscriptions to the events of
 * running jobs, sent as notifications after the answer that started them (methods_int.h). */
#include "methods_int.h"

#include <stdlib.h>
#include <string.h>

#include "config.h"
#include "scheduler.h"
#include "store.h"

/* One job.watch of a connection; the connection owns it (conn_user -> conn_state). */
struct conn_watch {
    struct methods *m;
    struct conn *conn;
    int64_t job;
    struct sched_watch *w;
    struct conn_watch *next;
};

struct conn_state {
    struct conn_watch *watches;
    size_t nwatches;
};

static struct conn_state *state_of(struct conn *c)
{
    void **u = conn_user(c);
    if (!*u)
        *u = calloc(1, sizeof(struct conn_state));
    return *u;
}

static void watch_remove(struct conn_state *cs, struct conn_watch *w)
{
    struct conn_watch **p;
    for (p = &cs->watches; *p; p = &(*p)->next)
        if (*p == w) {
            *p = w->next;
            cs->nwatches--;
            conn_set_watching(w->conn, cs->nwatches > 0);
            free(w);
            return;
        }
}

void methods_watch_conn_closed(struct methods *m, struct conn *c)
{
    struct conn_state *cs = *conn_user(c);
    if (!cs)
        return;
    while (cs->watches) {
        struct conn_watch *w = cs->watches;
        cs->watches = w->next;
        if (m->sched)
            sched_unwatch(m->sched, w->w);
        free(w);
    }
    free(cs);
    *conn_user(c) = NULL;
}

static void on_watch_event(const char *method, json_t *event, void *data)
{
    struct conn_watch *w = data;
    size_t n = 0;
    char *line = rpc_notification_line(method, json_incref(event), &n);
    if (!line) {
        /* A lost event would leave the client waiting (for job.done, forever): it is told,
         * and the connection ends. */
        char *err = rpc_error_line(NULL, RPC_INTERNAL_ERROR,
                                   "out of memory: job.watch events were lost", NULL, &n);
        conn_close_after_write(w->conn);
        conn_send(w->conn, err, n);
    } else {
        conn_send(w->conn, line, n);
    }
    if (!strcmp(method, "job.done")) {
        /* The scheduler ends the watch itself after job.done. */
        struct conn_state *cs = *conn_user(w->conn);
        if (cs)
            watch_remove(cs, w);
    }
}

/* The answer to a watch of a job that is no longer active, and its job.done at once:
 * {"response": ..., "done": ...} (METHOD_ANSWER_THEN_DONE). */
static json_t *ended_watch(struct methods *m, int64_t id, json_t *job)
{
    static const struct methods_field done_fields[] = {
        {"state", "state"}, {"stop_reason", "stop_reason"}, {"best_score", "best_score"}, {"default_score", "default_score"}, {NULL, NULL}};
    json_t *fresh = NULL, *res, *done;
    /* The row as the scheduler left it; the one read before is as good when this fails. */
    if (store_job_summary(m->store, id, &fresh, NULL, 0) == 0 && fresh)
        job = fresh;
    done = json_object();
    if (!done || json_object_set_new(done, "job", json_integer((json_int_t)id)) < 0 ||
        methods_copy_fields(done, job, done_fields) < 0 ||
        /* As the live job.done: a failed job says why. */
        (json_is_string(json_object_get(job, "error")) &&
         json_object_set(done, "error", json_object_get(job, "error")) < 0)) {
        json_decref(done);
        json_decref(fresh);
        return NULL;
    }
    /* seq: an ended job has notified every row of its trajectory. */
    res = json_pack("{s:{s:I, s:O*, s:O*, s:o}, s:o}", "response", "job", (json_int_t)id, "state",
                    json_object_get(job, "state"), "seq", json_object_get(job, "evaluations"),
                    "progress", methods_job_progress(m, id, job), "done", done);
    json_decref(fresh);
    return res;
}

static int m_job_watch(struct methods *m, struct conn *c, const json_t *p, json_t **res,
                       struct rpc_error *e)
{
    static const char *const known[] = {"job", NULL};
    struct conn_state *cs = state_of(c);
    struct conn_watch *w;
    json_t *job;
    int64_t id;
    int rc;
    if (!cs)
        return methods_oom(e);
    if (rpc_check_fields(p, "params", known, e) < 0 || methods_load_job(m, p, &id, &job, e) < 0)
        return -1;
    if (cs->nwatches >= m->cfg->limits.max_watches) {
        json_decref(job);
        return rpc_error_limit(e, "params.job", "max_watches",
                               (long long)m->cfg->limits.max_watches,
                               "params.job: this connection already watches %zu jobs (limit %zu)",
                             cs->nwatches, m->cfg->limits.max_watches);
    }
    w = calloc(1, sizeof(*w));
    if (!w) {
        /* Not "ended": only a job the scheduler does not run gets job.done now. */
        json_decref(job);
        return methods_oom(e);
    }
    rc = sched_watch(m->sched, id, on_watch_event, w, &w->w);
    if (rc == 0) {
        json_t *live = sched_job_progress(m->sched, id);
        *res = live ? json_pack("{s:I, s:O, s:O, s:o}", "job", (json_int_t)id, "state",
                                json_object_get(live, "state"), "seq",
                                json_object_get(live, "seq"), "progress",
                                methods_progress_public(live))
                    : NULL;
        /* A watch of a paused job says why at once: its job.state came before the watch. */
        if (*res && json_is_string(json_object_get(live, "paused_reason")) &&
            json_object_set(*res, "paused_reason", json_object_get(live, "paused_reason")) < 0) {
            json_decref(*res);
            *res = NULL;
        }
        json_decref(live);
        json_decref(job);
        if (!*res) {
            sched_unwatch(m->sched, w->w);
            free(w);
            return methods_oom(e);
        }
        w->m = m;
        w->conn = c;
        w->job = id;
        w->next = cs->watches;
        cs->watches = w;
        cs->nwatches++;
        conn_set_watching(c, 1);
        return 0;
    }
    free(w);
    if (rc != SCHED_ENOTFOUND) {
        json_decref(job);
        return methods_oom(e); /* the scheduler's only other failure */
    }
    *res = ended_watch(m, id, job);
    json_decref(job);
    return *res ? 0 : methods_oom(e);
}

static int m_job_unwatch(struct methods *m, struct conn *c, const json_t *p, json_t **res,
                         struct rpc_error *e)
{
    static const char *const known[] = {"job", NULL};
    struct conn_state *cs = *conn_user(c);
    struct conn_watch *w;
    json_int_t id;
    if (rpc_check_fields(p, "params", known, e) < 0 ||
        rpc_get_job(p, "params", RPC_REQUIRED, &id, e) < 0)
        return -1;
    for (w = cs ? cs->watches : NULL; w; w = w->next)
        if (w->job == id) {
            sched_unwatch(m->sched, w->w);
            watch_remove(cs, w);
            break;
        }
    *res = json_pack("{s:I, s:b}", "job", id, "watching", 0);
    return *res ? 0 : methods_oom(e);
}

const struct method methods_watch_table[] = {
    {.name = "job.watch", .fn = m_job_watch, .flags = METHOD_ANSWER_THEN_DONE},
    {.name = "job.unwatch", .fn = m_job_unwatch},
    {.name = NULL},
};
