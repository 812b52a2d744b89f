/* pool.c: worker processes per adapter, one request in flight per worker, and every way a worker
 * can fail turned into a failed evaluation. Not a scheduler: requests are served in submission
 * order per adapter, and what they mean is the worker's business (adapters/PROTOCOL.md).
 *
 * A worker's life: worker_start() spawns it (own session, so pid == process group id) and opens
 * four handles (process, stdin, stdout, stderr). It ends when exit status *and* EOF on stdout and
 * stderr have all been seen (or the drain timer gives up on EOF): worker_reap() fails whatever
 * was still in flight, closes the four handles, and when the last close callback has run
 * (worker_gone()) the worker is restarted, after a backoff if its lives keep ending without a
 * single answer. One per-worker timer serves each phase in turn (request timeout, kill
 * escalation, drain, restart), so `action` says what it is armed for.
 */
#include "pool.h"

#include <errno.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define POOL_DEFAULT_MAX_LINE (1u << 20)
#define POOL_DEFAULT_KILL_GRACE_MS 2000
#define POOL_DEFAULT_DRAIN_MS 1000
#define POOL_DEFAULT_RESTART_BASE_MS 100
#define POOL_DEFAULT_RESTART_MAX_MS 30000
#define POOL_ERRLINE 1024 /* longest stderr piece forwarded at once */
#define POOL_REASON 512

struct pool_request {
    struct pool_request *next;
    char *line;          /* the encoded request with its '\n'; handed to the write once sent */
    size_t len;
    json_t *caller_id;   /* the caller's "id" (owned) or NULL */
    uint64_t id;         /* the pool's id, the one the worker must echo */
    pool_done_cb *cb;
    void *data;
    char reason[POOL_REASON]; /* for a failure delivered later from pool->deliver */
    char worker[64];
};

/* Only `line` outlives the request: a write may still be pending when its request has failed. */
struct pool_write {
    uv_write_t req;
    char *buf;
};

enum worker_state {
    W_DOWN,     /* no process and its handles are closed; a restart may be pending */
    W_IDLE,     /* running, nothing in flight */
    W_BUSY,     /* running, one request in flight; timer: the request's timeout */
    W_STOPPING, /* being stopped (timeout, garbage, shutdown); timer: the next escalation */
    W_REAPING,  /* dead and drained, its four handles closing */
};

enum timer_action { T_NONE, T_TIMEOUT, T_TERM, T_KILL, T_DRAIN, T_RESTART };

struct pool_worker {
    struct pool_adapter *ad;
    char name[64];
    uv_process_t proc;
    uv_pipe_t in, out, err;
    unsigned proc_handles; /* of the four above, how many are open (or closing) */
    uv_timer_t timer;
    enum timer_action action;
    enum worker_state state;
    int pid;
    int exited, out_eof, err_eof;
    int64_t exit_status;
    int term_signal;
    int discard;        /* stdout is no longer trusted: read and drop until EOF */
    int answered;       /* this life answered at least one request */
    unsigned unproductive; /* consecutive lives that ended without an answer */
    struct pool_request *inflight;
    char doom[POOL_REASON]; /* set when the pool kills the worker with a request in flight */
    char *line;         /* stdout bytes not yet cut into lines; up to max_line + 1 */
    size_t line_len, line_cap;
    char errline[POOL_ERRLINE + 1];
    size_t errline_len;
    char lastlog[200];  /* last stderr line, quoted in "exited with status" reasons */
    uint64_t requests, failures, restarts, starts;
};

struct pool_adapter {
    struct pool *pool;
    char *name;
    char **argv;
    unsigned timeout_ms;
    unsigned nworkers;
    struct pool_worker *workers;
    struct pool_request *queue_head, *queue_tail;
    size_t queued;
    char start_error[POOL_REASON]; /* why the last start failed; "" once a worker runs */
};

static void worker_start(struct pool_worker *w);
static void worker_dispatch(struct pool_worker *w);
static void on_handle_closed(uv_handle_t *h);

/* ---- small helpers ---- */

static const char *signal_name(int sig)
{
    switch (sig) {
    case SIGSEGV: return "SIGSEGV";
    case SIGABRT: return "SIGABRT";
    case SIGKILL: return "SIGKILL";
    case SIGBUS: return "SIGBUS";
    case SIGFPE: return "SIGFPE";
    case SIGILL: return "SIGILL";
    case SIGTERM: return "SIGTERM";
    case SIGINT: return "SIGINT";
    case SIGHUP: return "SIGHUP";
    case SIGQUIT: return "SIGQUIT";
    case SIGPIPE: return "SIGPIPE";
    case SIGTRAP: return "SIGTRAP";
    case SIGSYS: return "SIGSYS";
    case SIGXCPU: return "SIGXCPU";
    case SIGXFSZ: return "SIGXFSZ";
    case SIGALRM: return "SIGALRM";
    case SIGUSR1: return "SIGUSR1";
    case SIGUSR2: return "SIGUSR2";
    default: return NULL;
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

static void request_free(struct pool_request *req)
{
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

static void deliver_deferred(struct pool *pool);

static void on_deliver(uv_timer_t *t)
{
    deliver_deferred(t->data);
}

static void defer_failure(struct pool *pool, struct pool_request *req, const char *reason)
{
    snprintf(req->reason, sizeof req->reason, "%s", reason);
    req->next = NULL;
    if (pool->deferred_tail)
        pool->deferred_tail->next = req;
    else
        pool->deferred_head = req;
    pool->deferred_tail = req;
    if (!pool->closing)
        uv_timer_start(&pool->deliver, on_deliver, 0, 0);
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
        if (ad->workers[i].state == W_IDLE || ad->workers[i].state == W_BUSY)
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

static void pool_handle_closed(struct pool *pool)
{
    if (--pool->open_handles > 0 || !pool->closing)
        return;
    /* Every handle is closed: nothing can call back into the pool any more. */
    for (size_t i = 0; i < pool->nadapters; i++) {
        struct pool_adapter *ad = pool->adapters[i];
        for (unsigned k = 0; k < ad->nworkers; k++)
            free(ad->workers[k].line);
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

static void on_pool_timer_closed(uv_handle_t *h)
{
    pool_handle_closed(h->data);
}

static void on_worker_timer_closed(uv_handle_t *h)
{
    struct pool_worker *w = h->data;
    pool_handle_closed(w->ad->pool);
}

static void worker_timer(struct pool_worker *w, enum timer_action action, uint64_t ms);

/* The pool's own remarks about a worker go where the worker's stderr goes. */
static void pool_note(const struct pool_worker *w, const char *line)
{
    const struct pool *pool = w->ad->pool;
    if (pool->opt.log)
        pool->opt.log(w->name, line, pool->opt.log_data);
    else
        fprintf(stderr, "%s: %s\n", w->name, line);
}

/* Signals the worker's whole process group: a meshing child the worker forked must not outlive
 * it. The group id is the pid because workers start in their own session. */
static void worker_signal(struct pool_worker *w, int sig)
{
    if (w->pid <= 0 || w->exited)
        return;
    if (kill(-w->pid, sig) != 0)
        uv_process_kill(&w->proc, sig);
}

/* ---- the end of a worker's life ---- */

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
    const char *sig = signal_name(w->term_signal);
    if (w->ad->pool->closing && !w->doom[0])
        snprintf(buf, len, "pool closed before the worker answered");
    else if (w->doom[0])
        snprintf(buf, len, "%s", w->doom);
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

/* Dead and drained (or given up on): no more answers can come. */
static void worker_reap(struct pool_worker *w)
{
    struct pool_adapter *ad = w->ad;
    char reason[POOL_REASON];

    uv_timer_stop(&w->timer);
    w->action = T_NONE;
    exit_reason(w, reason, sizeof reason);
    if (!w->answered) {
        w->unproductive++;
        if (!w->inflight && !ad->pool->closing && !w->doom[0]) {
            /* Died before it was given anything: a start failure, not a request's fault. */
            const char *sig = signal_name(w->term_signal);
            if (w->term_signal)
                snprintf(ad->start_error, sizeof ad->start_error,
                         "cannot start worker: %s died at startup of signal %d (%s)",
                         ad->argv[0], w->term_signal, sig ? sig : "?");
            else
                snprintf(ad->start_error, sizeof ad->start_error,
                         "cannot start worker: %s exited with status %lld at startup%s%s%s",
                         ad->argv[0], (long long)w->exit_status,
                         w->lastlog[0] ? " (last log: " : "", w->lastlog,
                         w->lastlog[0] ? ")" : "");
        }
    } else {
        w->unproductive = 0;
    }
    struct pool_request *req = w->inflight;
    w->inflight = NULL;
    w->state = W_REAPING;
    worker_close_handles(w);
    if (req) {
        w->failures++;
        request_finish(req, POOL_FAILED, NULL, reason);
    }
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
    const struct pool_options *o = &w->ad->pool->opt;
    if (w->unproductive == 0)
        return 0;
    uint64_t d = o->restart_base_ms;
    for (unsigned i = 1; i < w->unproductive && d < o->restart_max_ms; i++)
        d *= 2;
    return d < o->restart_max_ms ? d : o->restart_max_ms;
}

/* The last of the four handles is closed: the worker struct may be reused for a new process. */
static void worker_gone(struct pool_worker *w)
{
    struct pool *pool = w->ad->pool;
    w->state = W_DOWN;
    w->pid = 0;
    if (pool->closing) {
        uv_close((uv_handle_t *)&w->timer, on_worker_timer_closed);
        return;
    }
    adapter_fail_queue_if_dead(w->ad);
    worker_timer(w, T_RESTART, restart_delay(w));
}

static void on_handle_closed(uv_handle_t *h)
{
    struct pool_worker *w = h->data;
    struct pool *pool = w->ad->pool;
    /* worker_gone() may close the timer, which keeps open_handles above zero until it is
     * closed, so the pool cannot finish under our feet here. */
    if (--w->proc_handles == 0)
        worker_gone(w);
    pool_handle_closed(pool);
}

static void on_worker_exit(uv_process_t *proc, int64_t exit_status, int term_signal)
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
        worker_timer(w, T_DRAIN, w->ad->pool->opt.drain_ms);
}

/* ---- garbage, timeouts, escalation ---- */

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

    struct pool_request *req = w->inflight;
    w->inflight = NULL;
    w->discard = 1;
    w->line_len = 0;
    snprintf(w->doom, sizeof w->doom, "%s", reason);
    if (w->action == T_TIMEOUT) { /* keep a drain or escalation timer running */
        uv_timer_stop(&w->timer);
        w->action = T_NONE;
    }
    w->state = W_STOPPING;
    worker_signal(w, SIGKILL);
    if (req) {
        w->failures++;
        request_finish(req, POOL_FAILED, NULL, reason);
    } else {
        pool_note(w, reason); /* nobody's request carries it: tell the operator */
    }
}

static void on_timer(uv_timer_t *t)
{
    struct pool_worker *w = t->data;
    struct pool *pool = w->ad->pool;
    enum timer_action action = w->action;
    w->action = T_NONE;

    switch (action) {
    case T_TIMEOUT: {
        /* The worker enforces the timeout on its own meshing child; getting here means the
         * worker itself stopped answering. Fail now rather than after the kill grace. */
        char reason[POOL_REASON];
        snprintf(reason, sizeof reason, "timeout after %g s", w->ad->timeout_ms / 1000.0);
        struct pool_request *req = w->inflight;
        w->inflight = NULL;
        w->discard = 1;
        snprintf(w->doom, sizeof w->doom, "%s", reason);
        w->state = W_STOPPING;
        worker_signal(w, SIGTERM);
        worker_timer(w, T_KILL, pool->opt.kill_grace_ms);
        if (req) {
            w->failures++;
            request_finish(req, POOL_FAILED, NULL, reason);
        }
        break;
    }
    case T_TERM:
        worker_signal(w, SIGTERM);
        worker_timer(w, T_KILL, pool->opt.kill_grace_ms);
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
        if (!pool->closing)
            worker_start(w);
        break;
    case T_NONE:
        break;
    }
}

static void worker_timer(struct pool_worker *w, enum timer_action action, uint64_t ms)
{
    w->action = action;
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
    if (!req) {
        json_decref(resp);
        worker_garbage(w, "a line while no request was in flight");
        return;
    }
    json_t *id = json_object_get(resp, "id");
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

    w->inflight = NULL;
    w->answered = 1;
    w->unproductive = 0;
    if (w->action == T_TIMEOUT) {
        uv_timer_stop(&w->timer);
        w->action = T_NONE;
    }
    if (w->state == W_BUSY)
        w->state = W_IDLE;
    if (st == POOL_FAILED)
        w->failures++;
    if (req->caller_id)
        json_object_set(resp, "id", req->caller_id);
    else
        json_object_del(resp, "id");
    /* `reason` points into resp, which lives until after the callback. */
    request_finish(req, st, resp, reason);
    json_decref(resp);
    worker_dispatch(w);
}

/* Cuts the buffered stdout into lines. An answer's callback may submit to this very worker or
 * close the pool; the loop re-reads the worker's state after each line. */
static void worker_cut_lines(struct pool_worker *w)
{
    size_t max_line = w->ad->pool->opt.max_line;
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
    size_t cap_max = w->ad->pool->opt.max_line + 1;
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
    /* line_len <= max_line < line_cap after every read, so there is room for one byte; a
     * failed realloc only means smaller reads. */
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
    pool_note(w, tmp);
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

static void on_write(uv_write_t *wr, int status)
{
    struct pool_write *pw = (struct pool_write *)wr;
    /* A failed write means the worker is dying or dead; its exit settles the request. */
    (void)status;
    free(pw->buf);
    free(pw);
}

static void worker_send(struct pool_worker *w, struct pool_request *req)
{
    struct pool *pool = w->ad->pool;
    snprintf(req->worker, sizeof req->worker, "%s", w->name);
    w->inflight = req;
    w->state = W_BUSY;
    w->requests++;
    worker_timer(w, T_TIMEOUT, (uint64_t)w->ad->timeout_ms + pool->opt.timeout_grace_ms);

    struct pool_write *pw = malloc(sizeof *pw);
    int r = UV_ENOMEM;
    if (pw) {
        pw->buf = req->line;
        uv_buf_t b = uv_buf_init(pw->buf, (unsigned)req->len);
        r = uv_write(&pw->req, (uv_stream_t *)&w->in, &b, 1, on_write);
        if (r == 0) {
            req->line = NULL; /* the write owns it now */
            return;
        }
        free(pw);
    }
    /* Cannot talk to it: kill it, and its death fails the request (asynchronously, which
     * matters when we were called from pool_submit). */
    snprintf(w->doom, sizeof w->doom, "cannot write to worker: %s", uv_strerror(r));
    w->discard = 1;
    w->state = W_STOPPING;
    worker_signal(w, SIGKILL);
    worker_timer(w, T_KILL, pool->opt.kill_grace_ms);
}

static void worker_dispatch(struct pool_worker *w)
{
    if (w->state != W_IDLE || w->exited || w->ad->pool->closing)
        return;
    struct pool_request *req = queue_pop(w->ad);
    if (req)
        worker_send(w, req);
}

/* ---- starting ---- */

static void worker_start(struct pool_worker *w)
{
    struct pool_adapter *ad = w->ad;
    struct pool *pool = ad->pool;

    w->exited = w->out_eof = w->err_eof = 0;
    w->exit_status = 0;
    w->term_signal = 0;
    w->discard = 0;
    w->answered = 0;
    w->doom[0] = '\0';
    w->line_len = 0;
    w->errline_len = 0;
    w->lastlog[0] = '\0';
    w->inflight = NULL;

    uv_pipe_init(pool->loop, &w->in, 0);
    uv_pipe_init(pool->loop, &w->out, 0);
    uv_pipe_init(pool->loop, &w->err, 0);
    w->in.data = w->out.data = w->err.data = w->proc.data = w;

    uv_stdio_container_t stdio[3] = {
        {.flags = UV_CREATE_PIPE | UV_READABLE_PIPE, .data.stream = (uv_stream_t *)&w->in},
        {.flags = UV_CREATE_PIPE | UV_WRITABLE_PIPE, .data.stream = (uv_stream_t *)&w->out},
        {.flags = UV_CREATE_PIPE | UV_WRITABLE_PIPE, .data.stream = (uv_stream_t *)&w->err},
    };
    uv_process_options_t po = {
        .exit_cb = on_worker_exit,
        .file = ad->argv[0],
        .args = ad->argv,
        /* Own session: pid == group id, so one kill(-pid) reaches the worker's children, and a
         * Ctrl-C meant for the daemon's terminal does not reach the workers behind its back. */
        .flags = UV_PROCESS_DETACHED,
        .stdio_count = 3,
        .stdio = stdio,
    };
    int r = uv_spawn(pool->loop, &w->proc, &po);
    /* Even a failed spawn leaves four initialised handles that must be closed. */
    w->proc_handles = 4;
    pool->open_handles += 4;
    if (r < 0) {
        snprintf(ad->start_error, sizeof ad->start_error, "cannot start worker: %s: %s",
                 ad->argv[0], uv_strerror(r));
        pool_note(w, ad->start_error);
        w->unproductive++;
        w->state = W_REAPING;
        worker_close_handles(w);
        return;
    }
    w->pid = w->proc.pid;
    if (w->starts++ > 0)
        w->restarts++;
    ad->start_error[0] = '\0';
    w->state = W_IDLE;
    uv_read_start((uv_stream_t *)&w->out, on_out_alloc, on_out_read);
    uv_read_start((uv_stream_t *)&w->err, on_err_alloc, on_err_read);
    worker_dispatch(w);
}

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
        if (strcmp(pool->adapters[i]->name, name) == 0)
            return pool->adapters[i];
    return NULL;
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
    ad->timeout_ms = e->timeout_ms ? e->timeout_ms : ADAPTERS_CONFIG_DEFAULT_TIMEOUT_MS;
    ad->nworkers = e->instances;
    pool->adapters[pool->nadapters++] = ad;

    for (unsigned i = 0; i < ad->nworkers; i++) {
        struct pool_worker *w = &ad->workers[i];
        w->ad = ad;
        snprintf(w->name, sizeof w->name, "%s#%u", ad->name, i);
        uv_timer_init(pool->loop, &w->timer);
        w->timer.data = w;
        pool->open_handles++;
        w->state = W_DOWN;
        worker_start(w);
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
    if (json_object_set_new(request, "id", id) != 0) {
        id = NULL;
        r = UV_ENOMEM;
        goto out;
    }
    id = NULL;
    char *s = json_dumps(request, JSON_COMPACT);
    size_t n = s ? strlen(s) : 0;
    if (!s || !(req->line = realloc(s, n + 2))) {
        free(s);
        r = UV_ENOMEM;
        goto out;
    }
    req->line[n] = '\n';
    req->line[n + 1] = '\0';
    req->len = n + 1;

    if (ad->start_error[0] && !adapter_has_live_worker(ad)) {
        defer_failure(pool, req, ad->start_error);
        req = NULL;
        goto out;
    }
    for (unsigned i = 0; i < ad->nworkers; i++) {
        struct pool_worker *w = &ad->workers[i];
        if (w->state == W_IDLE && !w->exited && !ad->queue_head) {
            worker_send(w, req);
            req = NULL;
            goto out;
        }
    }
    if (ad->queue_tail)
        ad->queue_tail->next = req;
    else
        ad->queue_head = req;
    ad->queue_tail = req;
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
        while ((req = queue_pop(pool->adapters[i]))) {
            snprintf(req->reason, sizeof req->reason, "pool closed");
            req->next = NULL;
            if (pool->deferred_tail)
                pool->deferred_tail->next = req;
            else
                pool->deferred_head = req;
            pool->deferred_tail = req;
        }
    }
    uv_timer_stop(&pool->deliver);
    deliver_deferred(pool);

    for (size_t i = 0; i < pool->nadapters; i++) {
        struct pool_adapter *ad = pool->adapters[i];
        for (unsigned k = 0; k < ad->nworkers; k++) {
            struct pool_worker *w = &ad->workers[k];
            switch (w->state) {
            case W_DOWN:
                uv_timer_stop(&w->timer);
                uv_close((uv_handle_t *)&w->timer, on_worker_timer_closed);
                break;
            case W_IDLE:
            case W_BUSY:
                if (w->exited)
                    break; /* already dead, waiting for its pipes to drain */
                /* EOF on stdin asks the worker to finish its request and exit; signals follow
                 * only if it does not. */
                if (!uv_is_closing((uv_handle_t *)&w->in))
                    uv_close((uv_handle_t *)&w->in, on_handle_closed);
                w->state = W_STOPPING;
                worker_timer(w, T_TERM, pool->opt.kill_grace_ms);
                break;
            case W_STOPPING: /* already being killed; its escalation continues */
            case W_REAPING:  /* worker_gone() closes the timer */
                break;
            }
        }
    }
    uv_close((uv_handle_t *)&pool->deliver, on_pool_timer_closed);
}

size_t pool_worker_count(const struct pool *pool)
{
    size_t n = 0;
    for (size_t i = 0; i < pool->nadapters; i++)
        n += pool->adapters[i]->nworkers;
    return n;
}

static const struct pool_worker *pool_worker_at(const struct pool *pool, size_t i)
{
    for (size_t a = 0; a < pool->nadapters; a++) {
        if (i < pool->adapters[a]->nworkers)
            return &pool->adapters[a]->workers[i];
        i -= pool->adapters[a]->nworkers;
    }
    return NULL;
}

static void worker_info(const struct pool_worker *w, struct pool_worker_info *out)
{
    snprintf(out->name, sizeof out->name, "%s", w->name);
    out->pid = (w->state == W_DOWN || w->state == W_REAPING || w->exited) ? 0 : w->pid;
    out->busy = w->inflight != NULL;
    out->requests = w->requests;
    out->failures = w->failures;
    out->restarts = w->restarts;
}

int pool_worker_info(const struct pool *pool, size_t i, struct pool_worker_info *out)
{
    const struct pool_worker *w = pool_worker_at(pool, i);
    if (!w)
        return UV_EINVAL;
    worker_info(w, out);
    return 0;
}

json_t *pool_stats(const struct pool *pool)
{
    json_t *adapters = json_array();
    if (!adapters)
        return NULL;
    for (size_t a = 0; a < pool->nadapters; a++) {
        const struct pool_adapter *ad = pool->adapters[a];
        json_t *workers = json_array();
        for (unsigned k = 0; workers && k < ad->nworkers; k++) {
            struct pool_worker_info in;
            worker_info(&ad->workers[k], &in);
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
