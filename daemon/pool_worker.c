/* pool_worker.c: the life of one worker process (see pool_worker.h). Not the queue, not the
 * adapters: the owner (pool.c) decides what to send, this file decides what became of it.
 *
 * A life: worker_start() spawns the process (its own process group, so pid == group id) and opens
 * four handles (process, stdin, stdout, stderr). It ends when exit status *and* EOF on stdout and
 * stderr have all been seen (or the drain timer gives up on EOF): worker_reap() fails whatever
 * was still in flight, closes the four handles, and when the last close callback has run
 * (worker_gone()) the worker is restarted, after a backoff if its lives keep ending without a
 * single answer. One timer serves each phase in turn (request timeout, kill escalation, drain,
 * restart), so `action` says what it is armed for.
 */
#define _GNU_SOURCE /* cpu_set_t, sched_setaffinity */
#include "pool_worker.h"

#include <sched.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../util/array.h"
#include "../util/signame.h"

static void worker_start(struct pool_worker *w);
static void worker_timer(struct pool_worker *w, enum pool_worker_timer action, uint64_t ms);

/* ---- cluster launchers ----
 *
 * A worker started through srun is a Slurm job step; when Slurm ends it, the pool sees only
 * srun's exit status (SIGTERM 143, SIGKILL 137, 1), which would read "worker exited with
 * status 143". srun and slurmstepd say what happened on stderr, so those lines name the
 * failure instead. None of these is the parameters' fault: the request fails with no worker
 * answer, which the scheduler re-queues (daemon/scheduler.c, transient()). Ranks: a line that
 * says why (preempted, node failure) beats one that says only that the step was cancelled,
 * which beats srun's generic "task 0: Killed". Messages as Slurm 22.05 prints them. */
static const struct cluster_pattern {
    const char *needle, *needle2; /* both must occur (needle2 may be NULL) */
    int rank;
    const char *what;
} cluster_patterns[] = {
    {"DUE TO PREEMPTION", NULL, 5, "Slurm: job step preempted"},
    {"PREEMPTED", NULL, 5, "Slurm: job step preempted"},
    {"DUE TO NODE FAILURE", NULL, 5, "Slurm: node lost mid-evaluation"},
    {"Node failure", NULL, 5, "Slurm: node lost mid-evaluation"},
    {"NODE_FAIL", NULL, 5, "Slurm: node lost mid-evaluation"},
    {"DUE TO TIME LIMIT", NULL, 5, "Slurm: job step reached its time limit"},
    {"Partition in DOWN state", NULL, 4, "Slurm: partition down"},
    {"Required partition not available", NULL, 4, "Slurm: partition down"},
    {"invalid partition", NULL, 4, "Slurm: invalid partition"},
    {"Invalid partition", NULL, 4, "Slurm: invalid partition"},
    {"CANCELLED", "STEP", 3, "Slurm: job step cancelled"},
    {"CANCELLED", "JOB", 3, "Slurm: job cancelled"},
    {"has been revoked", NULL, 3, "Slurm: job allocation revoked"},
    {"Unable to allocate resources", NULL, 2, "Slurm: cannot allocate resources"},
    {"Job step aborted", NULL, 2, "Slurm: job step killed"},
    {"task 0: Killed", NULL, 1, "Slurm: job step killed"},
    {"task 0: Terminated", NULL, 1, "Slurm: job step killed"},
    {"communication connection failure", NULL, 1, "Slurm: lost contact with the node"},
};

static void worker_cluster_note(struct pool_worker *w, const char *line)
{
    if (strncmp(line, "srun:", 5) != 0 && strncmp(line, "slurmstepd", 10) != 0)
        return;
    for (size_t i = 0; i < sizeof cluster_patterns / sizeof cluster_patterns[0]; i++) {
        const struct cluster_pattern *p = &cluster_patterns[i];
        if (!strstr(line, p->needle) || (p->needle2 && !strstr(line, p->needle2)))
            continue;
        if (p->rank > w->cluster_rank) {
            w->cluster_rank = p->rank;
            snprintf(w->cluster, sizeof w->cluster, "%s (%.300s)", p->what, line);
        }
        return;
    }
}

/* snprintf("%s") without the truncation warning: here cutting is the point. */
static void copy_truncated(char *dst, size_t size, const char *src)
{
    size_t n = strlen(src);
    if (n >= size)
        n = size - 1;
    memcpy(dst, src, n);
    dst[n] = '\0';
}

/* The pool's own remarks about a worker go where the worker's stderr goes. */
static void worker_note(const struct pool_worker *w, const char *line)
{
    const struct pool_options *o = w->cfg->opt;
    if (o->log)
        o->log(w->name, line, o->log_data);
    else
        fprintf(stderr, "%s: %s\n", w->name, line);
}

/* Hands a request that ended back to the owner. */
static void worker_finish(struct pool_worker *w, struct pool_request *req,
                          enum pool_status status, json_t *response, const char *reason)
{
    if (status == POOL_FAILED)
        w->failures++;
    w->cfg->owner->finish(w, req, status, response, reason);
}

/* Signals the worker's whole process group: a meshing child the worker forked must not outlive
 * it. The group id is the pid: a worker makes its own group first thing (or starts in its own
 * session, own_session); until then it has no child, and the process alone is signalled. */
static void worker_signal(struct pool_worker *w, int sig)
{
    if (w->pid <= 0 || w->exited)
        return;
    if (kill(-w->pid, sig) != 0)
        uv_process_kill(&w->proc, sig);
}

/* The request queued behind the one in flight (pool_worker_send) never started: whatever
 * ended the worker says nothing about it, so it goes back to the owner. */
static void worker_unstarted(struct pool_worker *w, struct pool_request *req)
{
    if (!req)
        return;
    req->worker[0] = '\0';
    w->cfg->owner->requeue(w, req);
}

/* The backstop for a worker that stops answering, armed for the request it works on: it
 * allows for a geometry that loads first (the worker enforces both limits itself). */
static void worker_arm_timeout(struct pool_worker *w)
{
    worker_timer(w, T_TIMEOUT, (uint64_t)w->cfg->timeout_ms + w->cfg->load_timeout_ms +
                                   w->cfg->opt->timeout_grace_ms);
}

/* ---- the end of a life ---- */

static void on_timer_closed(uv_handle_t *h)
{
    struct pool_worker *w = h->data;
    w->cfg->owner->closed(w);
}

static void worker_gone(struct pool_worker *w);

static void on_handle_closed(uv_handle_t *h)
{
    struct pool_worker *w = h->data;
    if (--w->proc_handles == 0)
        worker_gone(w);
}

static void worker_close_handles(struct pool_worker *w)
{
    uv_handle_t *hs[] = {(uv_handle_t *)&w->proc, (uv_handle_t *)&w->in, (uv_handle_t *)&w->out,
                         (uv_handle_t *)&w->err};
    for (size_t i = 0; i < sizeof hs / sizeof hs[0]; i++)
        if (!uv_is_closing(hs[i]))
            uv_close(hs[i], on_handle_closed);
}

static void exit_reason(const struct pool_worker *w, char *buf, size_t len)
{
    const char *sig = signame(w->term_signal);
    if (w->doom[0] && w->cluster[0])
        snprintf(buf, len, "%.100s; %s", w->doom, w->cluster);
    else if (w->doom[0])
        snprintf(buf, len, "%s", w->doom);
    else if (w->stopping)
        snprintf(buf, len, "pool closed before the worker answered");
    else if (w->cluster[0])
        snprintf(buf, len, "%s", w->cluster);
    else if (w->term_signal && sig)
        snprintf(buf, len, "mesher crashed: %s", sig);
    else if (w->term_signal)
        snprintf(buf, len, "mesher crashed: signal %d", w->term_signal);
    else if (w->lastlog[0])
        snprintf(buf, len, "worker exited with status %lld before answering (last log: %s)",
                 (long long)w->exit_status, w->lastlog);
    else
        snprintf(buf, len, "worker exited with status %lld before answering",
                 (long long)w->exit_status);
}

/* Set when this life counts as a failed start; handed to the owner's `down`. */
static char *start_error_of(struct pool_worker *w, char *buf, size_t len)
{
    if (w->answered || w->inflight || w->stopping || w->doom[0] || w->requests_this_life)
        return NULL;
    const char *sig = signame(w->term_signal);
    if (w->cluster[0])
        snprintf(buf, len, "cannot start worker: %s", w->cluster);
    else if (w->term_signal)
        snprintf(buf, len, "cannot start worker: %s died at startup of signal %d (%s)",
                 w->cfg->argv[0], w->term_signal, sig ? sig : "?");
    else
        snprintf(buf, len, "cannot start worker: %s exited with status %lld at startup%s%s%s",
                 w->cfg->argv[0], (long long)w->exit_status, w->lastlog[0] ? " (last log: " : "",
                 w->lastlog, w->lastlog[0] ? ")" : "");
    return buf;
}

/* Dead and drained (or given up on): no more answers can come. */
static void worker_reap(struct pool_worker *w)
{
    char reason[POOL_REASON];

    uv_timer_stop(&w->timer);
    w->action = T_NONE;
    exit_reason(w, reason, sizeof reason);
    if (!start_error_of(w, w->start_error, sizeof w->start_error))
        w->start_error[0] = '\0';
    if (w->answered)
        w->unproductive = 0;
    else
        w->unproductive++;
    struct pool_request *req = w->inflight, *next = w->queued;
    w->inflight = w->queued = NULL;
    w->withdrawn = 0;
    w->state = W_REAPING;
    worker_close_handles(w);
    if (req)
        worker_finish(w, req, POOL_FAILED, NULL, reason);
    worker_unstarted(w, next);
}

static void worker_maybe_reap(struct pool_worker *w)
{
    if (w->state == W_REAPING || w->state == W_DOWN)
        return;
    if (w->exited && w->out_eof && w->err_eof)
        worker_reap(w);
}

static uint64_t restart_delay(const struct pool_worker *w)
{
    const struct pool_options *o = w->cfg->opt;
    if (w->unproductive == 0)
        return 0;
    uint64_t d = o->restart_base_ms;
    for (unsigned i = 1; i < w->unproductive && d < o->restart_max_ms; i++)
        d *= 2;
    return d < o->restart_max_ms ? d : o->restart_max_ms;
}

/* The last of the four handles is closed: the struct may be reused for a new process. */
static void worker_gone(struct pool_worker *w)
{
    w->state = W_DOWN;
    w->pid = 0;
    if (w->stopping) {
        uv_close((uv_handle_t *)&w->timer, on_timer_closed);
        return;
    }
    worker_timer(w, T_RESTART, restart_delay(w));
    w->cfg->owner->down(w, w->start_error[0] ? w->start_error : NULL);
}

static void on_exit_status(uv_process_t *proc, int64_t exit_status, int term_signal)
{
    struct pool_worker *w = proc->data;
    /* Anything left in the group (a meshing child) is an orphan now: take it down before the
     * group id can be reused. */
    if (w->pid > 0)
        kill(-w->pid, SIGKILL);
    w->exited = 1;
    w->exit_status = exit_status;
    w->term_signal = term_signal;
    if (w->out_eof && w->err_eof)
        worker_reap(w);
    else
        worker_timer(w, T_DRAIN, w->cfg->opt->drain_ms);
}

/* ---- garbage, timeouts, escalation ---- */

/* The worker can no longer be trusted: it is to stop, whatever it still writes is discarded,
 * `reason` becomes the cause of its death, and its request is taken from it. Returns that
 * request (or NULL), for the caller to fail once the worker has been signalled. */
static struct pool_request *worker_condemn(struct pool_worker *w, const char *reason)
{
    struct pool_request *req = w->inflight, *next = w->queued;
    w->inflight = w->queued = NULL;
    w->discard = 1;
    snprintf(w->doom, sizeof w->doom, "%s", reason);
    w->state = W_STOPPING;
    worker_unstarted(w, next);
    return req;
}

/* The worker said something that is not an answer to its request: its state is unknown, so it
 * is killed at once and its request fails with what was wrong. */
static void worker_garbage(struct pool_worker *w, const char *fmt, ...)
{
    char what[POOL_REASON - 32], reason[POOL_REASON];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(what, sizeof what, fmt, ap);
    va_end(ap);
    snprintf(reason, sizeof reason, "worker answered garbage: %s", what);

    struct pool_request *req = worker_condemn(w, reason);
    w->line_len = 0;
    if (w->action == T_TIMEOUT) { /* keep a drain or escalation timer running */
        uv_timer_stop(&w->timer);
        w->action = T_NONE;
    }
    worker_signal(w, SIGKILL);
    if (req)
        worker_finish(w, req, POOL_FAILED, NULL, reason);
    else
        worker_note(w, reason); /* nobody's request carries it: tell the operator */
}

static void on_timer(uv_timer_t *t)
{
    struct pool_worker *w = t->data;
    const struct pool_options *o = w->cfg->opt;
    enum pool_worker_timer action = w->action;
    w->action = T_NONE;

    switch (action) {
    case T_TIMEOUT: {
        /* The worker enforces the timeout on its own meshing child; getting here means the
         * worker itself stopped answering. Fail now rather than after the kill grace. */
        char reason[POOL_REASON];
        /* Under srun the step may never have started (a partition down): say so if it said. */
        if (w->cluster[0])
            snprintf(reason, sizeof reason, "timeout after %g s; %s", w->cfg->timeout_ms / 1000.0,
                     w->cluster);
        else
            snprintf(reason, sizeof reason, "timeout after %g s", w->cfg->timeout_ms / 1000.0);
        struct pool_request *req = worker_condemn(w, reason);
        worker_signal(w, SIGTERM);
        worker_timer(w, T_KILL, o->kill_grace_ms);
        if (req)
            worker_finish(w, req, POOL_FAILED, NULL, reason);
        break;
    }
    case T_TERM:
        worker_signal(w, SIGTERM);
        worker_timer(w, T_KILL, o->kill_grace_ms);
        break;
    case T_KILL:
        worker_signal(w, SIGKILL);
        break;
    case T_DRAIN:
        /* Exited, but something (a grandchild that left the group) still holds a pipe. */
        uv_read_stop((uv_stream_t *)&w->out);
        uv_read_stop((uv_stream_t *)&w->err);
        w->out_eof = w->err_eof = 1;
        worker_maybe_reap(w);
        break;
    case T_RESTART:
        if (!w->stopping)
            worker_start(w);
        break;
    case T_NONE:
        break;
    }
}

static void worker_timer(struct pool_worker *w, enum pool_worker_timer action, uint64_t ms)
{
    w->action = action;
    /* libuv counts a timer from the loop's cached clock: after a long callback (a large
     * result-time sweep) or a caller outside the loop it is stale, and a backstop of the
     * evaluation's time limit would fire at once. */
    uv_update_time(w->timer.loop);
    uv_timer_start(&w->timer, on_timer, ms, 0);
}

/* ---- answers ---- */

static void worker_answer(struct pool_worker *w, const char *s, size_t len)
{
    if (w->discard)
        return;
    while (len > 0 && (s[len - 1] == '\r' || s[len - 1] == ' ' || s[len - 1] == '\t'))
        len--;
    if (len == 0)
        return; /* blank lines carry nothing; tolerated */

    json_error_t jerr;
    json_t *resp = json_loadb(s, len, 0, &jerr);
    if (!resp) {
        worker_garbage(w, "invalid JSON (%s)", jerr.text);
        return;
    }
    if (!json_is_object(resp)) {
        json_decref(resp);
        worker_garbage(w, "a line that is not a JSON object");
        return;
    }
    struct pool_request *req = w->inflight;
    json_t *id = json_object_get(resp, "id");
    if (w->withdrawn && json_is_integer(id) && (uint64_t)json_integer_value(id) == w->withdrawn) {
        json_decref(resp); /* pool_worker_withdraw: nobody waits for it */
        w->withdrawn = 0;
        return;
    }
    if (!req) {
        json_decref(resp);
        worker_garbage(w, "a line while no request was in flight");
        return;
    }
    if (!json_is_integer(id) || (uint64_t)json_integer_value(id) != req->id) {
        char *got = id ? json_dumps(id, JSON_ENCODE_ANY | JSON_COMPACT) : NULL;
        json_decref(resp);
        worker_garbage(w, "answer with id %s, expected %llu", got ? got : "(none)",
                       (unsigned long long)req->id);
        free(got);
        return;
    }
    const char *status = json_string_value(json_object_get(resp, "status"));
    enum pool_status st;
    const char *reason = NULL;
    if (status && strcmp(status, "ok") == 0) {
        st = POOL_OK;
    } else if (status && strcmp(status, "failed") == 0) {
        st = POOL_FAILED;
        reason = json_string_value(json_object_get(resp, "reason"));
        if (!reason)
            reason = "worker gave no reason";
    } else {
        json_decref(resp);
        worker_garbage(w, "\"status\" is not \"ok\" or \"failed\"");
        return;
    }

    /* The worker reads the request queued behind this one as it writes this answer: it is
     * the one in flight now. */
    w->inflight = w->queued;
    w->queued = NULL;
    w->answered = 1;
    w->unproductive = 0;
    if (w->action == T_TIMEOUT) {
        uv_timer_stop(&w->timer);
        w->action = T_NONE;
    }
    if (w->inflight && w->state == W_BUSY)
        worker_arm_timeout(w);
    else if (w->state == W_BUSY)
        w->state = W_IDLE;
    if (req->caller_id)
        json_object_set(resp, "id", req->caller_id);
    else
        json_object_del(resp, "id");
    /* The worker already meshes the request queued behind this one while the owner's callback
     * stores and tells this answer; one more from the adapter's queue takes its place. */
    if (pool_worker_room(w))
        w->cfg->owner->idle(w);
    /* `reason` points into resp, which lives until after the callback. */
    worker_finish(w, req, st, resp, reason);
    json_decref(resp);
    if (pool_worker_room(w))
        w->cfg->owner->idle(w);
}

/* Cuts the buffered stdout into lines. An answer's callback may send to this very worker or
 * stop it; the loop re-reads the worker's state after each line. */
static void worker_cut_lines(struct pool_worker *w)
{
    size_t max_line = w->cfg->opt->max_line;
    size_t start = 0;
    for (;;) {
        if (w->discard) {
            w->line_len = 0;
            return;
        }
        char *nl = memchr(w->line + start, '\n', w->line_len - start);
        if (!nl)
            break;
        size_t n = (size_t)(nl - (w->line + start));
        worker_answer(w, w->line + start, n);
        start += n + 1;
    }
    memmove(w->line, w->line + start, w->line_len - start);
    w->line_len -= start;
    if (w->line_len > max_line)
        worker_garbage(w, "line over %zu bytes", max_line);
}

static void on_out_alloc(uv_handle_t *h, size_t suggested, uv_buf_t *buf)
{
    struct pool_worker *w = h->data;
    size_t cap_max = w->cfg->opt->max_line + 1;
    (void)suggested;
    if (w->line_cap - w->line_len < 4096 && w->line_cap < cap_max) {
        size_t cap = w->line_cap ? w->line_cap * 2 : 16384;
        if (cap > cap_max)
            cap = cap_max;
        char *p = realloc(w->line, cap);
        if (p) {
            w->line = p;
            w->line_cap = cap;
        }
    }
    /* line_len <= max_line < line_cap after every read, so there is room for one byte (once
     * the first allocation succeeded; a zero-length buffer makes libuv report UV_ENOBUFS). */
    *buf = uv_buf_init(w->line + w->line_len, (unsigned)(w->line_cap - w->line_len));
}

static void on_out_read(uv_stream_t *s, ssize_t nread, const uv_buf_t *buf)
{
    struct pool_worker *w = s->data;
    (void)buf;
    if (nread > 0) {
        w->line_len += (size_t)nread;
        worker_cut_lines(w);
    } else if (nread < 0) {
        /* EOF or a read error: either way no more answers. A last line without '\n' is not an
         * answer (the protocol is one object per line); the exit decides the reason. */
        uv_read_stop(s);
        w->out_eof = 1;
        w->line_len = 0;
        worker_maybe_reap(w);
    }
}

/* ---- stderr: forwarded line by line with the worker's name ---- */

static void worker_log(struct pool_worker *w, const char *line, size_t len)
{
    char tmp[POOL_ERRLINE + 1];
    if (len > POOL_ERRLINE)
        len = POOL_ERRLINE;
    memcpy(tmp, line, len);
    tmp[len] = '\0';
    if (len > 0 && tmp[len - 1] == '\r')
        tmp[--len] = '\0';
    copy_truncated(w->lastlog, sizeof w->lastlog, tmp);
    worker_cluster_note(w, tmp);
    worker_note(w, tmp);
}

static void on_err_alloc(uv_handle_t *h, size_t suggested, uv_buf_t *buf)
{
    struct pool_worker *w = h->data;
    (void)suggested;
    *buf = uv_buf_init(w->errline + w->errline_len, (unsigned)(POOL_ERRLINE - w->errline_len));
}

static void on_err_read(uv_stream_t *s, ssize_t nread, const uv_buf_t *buf)
{
    struct pool_worker *w = s->data;
    (void)buf;
    if (nread > 0) {
        w->errline_len += (size_t)nread;
        size_t start = 0;
        char *nl;
        while ((nl = memchr(w->errline + start, '\n', w->errline_len - start))) {
            size_t n = (size_t)(nl - (w->errline + start));
            worker_log(w, w->errline + start, n);
            start += n + 1;
        }
        memmove(w->errline, w->errline + start, w->errline_len - start);
        w->errline_len -= start;
        if (w->errline_len == POOL_ERRLINE) { /* a long line: forward it in pieces */
            worker_log(w, w->errline, w->errline_len);
            w->errline_len = 0;
        }
    } else if (nread < 0) {
        if (w->errline_len > 0)
            worker_log(w, w->errline, w->errline_len);
        w->errline_len = 0;
        uv_read_stop(s);
        w->err_eof = 1;
        worker_maybe_reap(w);
    }
}

/* ---- sending ---- */

/* Only the line outlives its request: a write may still be pending when the request failed. */
struct worker_write {
    uv_write_t req;
    char *buf;
};

static void on_write(uv_write_t *wr, int status)
{
    struct worker_write *ww = (struct worker_write *)wr;
    /* A failed write means the worker is dying or dead; its exit settles the request. */
    (void)status;
    free(ww->buf);
    free(ww);
}

void pool_worker_send(struct pool_worker *w, struct pool_request *req)
{
    const struct pool_options *o = w->cfg->opt;
    snprintf(req->worker, sizeof req->worker, "%s", w->name);
    w->requests++;
    w->requests_this_life++;
    if (w->inflight) {
        /* Written behind the request in flight: the worker reads it the moment it has
         * answered that one, without waiting for the daemon to read the answer and send. */
        w->queued = req;
    } else {
        w->inflight = req;
        w->state = W_BUSY;
        worker_arm_timeout(w);
    }

    struct worker_write *ww = malloc(sizeof *ww);
    int r = UV_ENOMEM;
    /* A queued request keeps its line: it is sent again if this worker stops before it
     * starts (worker_unstarted). */
    int keep = w->queued == req;
    if (ww && (ww->buf = keep ? malloc(req->len) : req->line) != NULL) {
        if (keep)
            memcpy(ww->buf, req->line, req->len);
        uv_buf_t b = uv_buf_init(ww->buf, (unsigned)req->len);
        r = uv_write(&ww->req, (uv_stream_t *)&w->in, &b, 1, on_write);
        if (r == 0) {
            if (!keep)
                req->line = NULL; /* the write owns it now */
            return;
        }
        if (keep)
            free(ww->buf);
    }
    free(ww);
    /* Cannot talk to it: kill it, and its death fails the request (asynchronously, which
     * matters when we were called from pool_submit). */
    snprintf(w->doom, sizeof w->doom, "cannot write to worker: %s", uv_strerror(r));
    w->discard = 1;
    w->state = W_STOPPING;
    worker_signal(w, SIGKILL);
    worker_timer(w, T_KILL, o->kill_grace_ms);
}

/* ---- starting ---- */

static void worker_start(struct pool_worker *w)
{
    uv_loop_t *loop = w->cfg->loop;

    w->exited = w->out_eof = w->err_eof = 0;
    w->exit_status = 0;
    w->term_signal = 0;
    w->discard = 0;
    w->answered = 0;
    w->requests_this_life = 0;
    w->doom[0] = '\0';
    w->start_error[0] = '\0';
    w->line_len = 0;
    w->errline_len = 0;
    w->lastlog[0] = '\0';
    w->cluster[0] = '\0';
    w->cluster_rank = 0;
    w->ngeometries = 0; /* a new process has been sent nothing */
    w->inflight = w->queued = NULL;
    w->withdrawn = 0;

    uv_pipe_init(loop, &w->in, 0);
    uv_pipe_init(loop, &w->out, 0);
    uv_pipe_init(loop, &w->err, 0);
    w->in.data = w->out.data = w->err.data = w->proc.data = w;

    uv_stdio_container_t stdio[3] = {
        {.flags = UV_CREATE_PIPE | UV_READABLE_PIPE, .data.stream = (uv_stream_t *)&w->in},
        {.flags = UV_CREATE_PIPE | UV_WRITABLE_PIPE, .data.stream = (uv_stream_t *)&w->out},
        {.flags = UV_CREATE_PIPE | UV_WRITABLE_PIPE, .data.stream = (uv_stream_t *)&w->err},
    };
    uv_process_options_t po = {
        .exit_cb = on_exit_status,
        .file = w->cfg->argv[0],
        .args = (char **)w->cfg->argv,
        /* A worker makes its own process group (pid == group id, so one kill(-pid) reaches its
         * children, and a Ctrl-C meant for the daemon's terminal does not reach them behind
         * its back) and stays in the daemon's session: the kernel shares the CPUs between
         * sessions first (autogroups), so only inside one session do the workers' scheduling
         * policy and nice weigh against the daemon's loop. A launcher, which makes no group
         * of its own, gets a session for the same kill, and so does every worker of a daemon
         * whose session holds other work too (config.h). */
        .flags = w->cfg->own_session ? UV_PROCESS_DETACHED : 0,
        .stdio_count = 3,
        .stdio = stdio,
    };
    /* A worker with a CPU of its own is spawned from this thread pinned to that CPU: the child
     * inherits the mask at the fork, so the worker and everything it ever starts run there
     * from their first instruction. The thread's own mask comes back right after. */
    cpu_set_t saved, one;
    int pinned = 0;
    if (w->cpu >= 0 && w->cpu < CPU_SETSIZE && sched_getaffinity(0, sizeof saved, &saved) == 0) {
        CPU_ZERO(&one);
        CPU_SET(w->cpu, &one);
        pinned = sched_setaffinity(0, sizeof one, &one) == 0;
    }
    int r = uv_spawn(loop, &w->proc, &po);
    if (pinned)
        (void)sched_setaffinity(0, sizeof saved, &saved);
    /* Even a failed spawn leaves four initialised handles that must be closed. */
    w->proc_handles = 4;
    if (r < 0) {
        /* A bare name not in PATH is the common case with a launcher ("srun" not installed
         * on the daemon's machine): say it the way a shell would. */
        int not_found = r == UV_ENOENT && !strchr(w->cfg->argv[0], '/');
        snprintf(w->start_error, sizeof w->start_error, "cannot start worker: %s: %s",
                 w->cfg->argv[0], not_found ? "not found" : uv_strerror(r));
        worker_note(w, w->start_error);
        w->unproductive++;
        w->state = W_REAPING;
        worker_close_handles(w);
        return;
    }
    w->pid = w->proc.pid;
    if (w->starts++ > 0)
        w->restarts++;
    w->state = W_IDLE;
    uv_read_start((uv_stream_t *)&w->out, on_out_alloc, on_out_read);
    uv_read_start((uv_stream_t *)&w->err, on_err_alloc, on_err_read);
    w->cfg->owner->idle(w);
}

/* ---- public (to pool.c) ---- */

void pool_worker_init(struct pool_worker *w, const char *name,
                      const struct pool_worker_config *cfg, int cpu, void *data)
{
    memset(w, 0, sizeof *w);
    w->data = data;
    w->cfg = cfg;
    w->cpu = cpu;
    snprintf(w->name, sizeof w->name, "%s", name);
    uv_timer_init(cfg->loop, &w->timer);
    w->timer.data = w;
    w->state = W_DOWN;
    worker_start(w);
}

int pool_worker_idle(const struct pool_worker *w)
{
    return w->state == W_IDLE && !w->exited && !w->stopping;
}

int pool_worker_room(const struct pool_worker *w)
{
    return pool_worker_idle(w) || (w->state == W_BUSY && !w->queued && !w->exited &&
                                   !w->stopping && !w->discard);
}

struct pool_request *pool_worker_withdraw(struct pool_worker *w)
{
    struct pool_request *req = w->queued;
    if (!req)
        return NULL;
    w->queued = NULL;
    w->withdrawn = req->id;
    req->worker[0] = '\0';
    return req;
}

int pool_worker_live(const struct pool_worker *w)
{
    return (w->state == W_IDLE || w->state == W_BUSY) && !w->stopping;
}

void pool_worker_stop(struct pool_worker *w)
{
    if (w->stopping)
        return;
    w->stopping = 1;
    switch (w->state) {
    case W_DOWN:
        uv_timer_stop(&w->timer);
        uv_close((uv_handle_t *)&w->timer, on_timer_closed);
        break;
    case W_IDLE:
    case W_BUSY:
        if (w->exited)
            break; /* already dead, waiting for its pipes to drain */
        /* EOF on stdin asks the worker to finish its request and exit; signals follow only if
         * it does not. */
        if (!uv_is_closing((uv_handle_t *)&w->in))
            uv_close((uv_handle_t *)&w->in, on_handle_closed);
        w->state = W_STOPPING;
        worker_timer(w, T_TERM, w->cfg->opt->kill_grace_ms);
        break;
    case W_STOPPING: /* already being killed; its escalation continues */
    case W_REAPING:  /* worker_gone() closes the timer */
        break;
    }
}

int pool_worker_has_geometry(const struct pool_worker *w, const char *sha256)
{
    for (size_t i = 0; i < w->ngeometries; i++)
        if (!strcmp(w->geometries[i], sha256))
            return 1;
    return 0;
}

int pool_worker_add_geometry(struct pool_worker *w, const char *sha256)
{
    if (pool_worker_has_geometry(w, sha256))
        return 0;
    if (array_grow((void **)&w->geometries, &w->geometries_cap, w->ngeometries + 1,
                   sizeof *w->geometries) < 0)
        return UV_ENOMEM;
    copy_truncated(w->geometries[w->ngeometries++], 65, sha256);
    return 0;
}

void pool_worker_free(struct pool_worker *w)
{
    free(w->geometries);
    w->geometries = NULL;
    w->ngeometries = w->geometries_cap = 0;
    free(w->line);
    w->line = NULL;
    w->line_cap = w->line_len = 0;
}

void pool_worker_info_get(const struct pool_worker *w, struct pool_worker_info *out)
{
    snprintf(out->name, sizeof out->name, "%s", w->name);
    out->pid = (w->state == W_DOWN || w->state == W_REAPING || w->exited) ? 0 : w->pid;
    out->busy = w->inflight != NULL;
    out->requests = w->requests;
    out->failures = w->failures;
    out->restarts = w->restarts;
}
