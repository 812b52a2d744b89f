/* conn.c: one client connection (server.h, conn_*) — line framing, handing each request to
 * the dispatch callback, ordered and batched output, and the limits a peer can push against.
 * Listening, accepting and shutting down the whole server is server.c's business.
 *
 * Lifetime rules, libuv style: a connection is freed only in its close callback, never from
 * inside one of its own callbacks; a request handler that wants the connection gone marks it
 * (conn_close_after_write) and it is closed once its output is flushed. Every buffer a peer can
 * grow is bounded: the framer holds at most max_line bytes, and all connections together at
 * max_memory. A peer that does not read its answers is slowed down, not closed: past half of
 * max_output its requests are no longer read (CONN_OUTPUT_HIGH), which bounds what its answers
 * hold; events it did not ask for by a request (job.watch) are not held back, so a connection
 * whose output would pass max_output because of them is closed.
 *
 * Output keeps its order: lines queue behind the one write in flight and go out together in
 * the next (at most CONN_WRITE_BATCH lines per uv_write).
 *
 * A connection the server ends on its own account (over a limit, shutting down) gets its last
 * line delivered: closing a socket whose peer has sent data we never read makes the kernel
 * answer with a reset, and a reset can destroy the line in the peer's buffer before it is
 * read. So such a connection "lingers": its output is flushed, its write side shut down (FIN),
 * and what the peer still sends is read and discarded until it closes, for at most LINGER_MS,
 * then it is closed.
 */
#include "server_int.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "config.h"

/* Read buffer: one read at a time per connection; the framer copies what it keeps. */
#define READ_CHUNK 65536

static void conn_flush(struct conn *c);
static void conn_linger(struct conn *c);
static void on_alloc(uv_handle_t *h, size_t suggested, uv_buf_t *buf);
static void on_read(uv_stream_t *stream, ssize_t nread, const uv_buf_t *buf);
static void on_resume_idle(uv_idle_t *h);

/* What the connection holds now, against limits.max_memory (the read buffer is transient). */
static void conn_account(struct conn *c)
{
    size_t now = sizeof(*c) + c->framer.line.cap + c->unsent + c->npending;
    c->srv->mem = c->srv->mem - c->mem + now;
    c->mem = now;
}

static int over_budget(const struct conn *c, size_t more)
{
    return c->srv->mem + more > c->srv->cfg->limits.max_memory;
}

/* Takes the reserved places out of the queue: their owners free them (conn_reserved_send),
 * the connection no longer waits for them. */
static void detach_reserved(struct conn *c)
{
    struct conn_line **p = &c->queue;
    c->queue_tail = &c->queue;
    while (*p) {
        struct conn_line *l = *p;
        if (l->reserved) {
            *p = l->next;
            l->next = NULL;
            l->conn = NULL;
        } else {
            c->queue_tail = &l->next;
            p = &l->next;
        }
    }
}

static void out_lines_free(struct conn_line *l)
{
    while (l) {
        struct conn_line *n = l->next;
        free(l->buf);
        free(l);
        l = n;
    }
}

static void conn_on_close(uv_handle_t *h)
{
    struct conn *c = h->data;
    struct server *s = c->srv;
    detach_reserved(c);
    out_lines_free(c->queue);
    c->queue = NULL;
    c->unsent = 0;
    rpc_framer_free(&c->framer);
    free(c->pending);
    c->pending = NULL;
    s->mem -= c->mem;
    server_conn_gone(s, c);
    free(c);
}

/* Closes now (queued output is dropped); the memory goes in the close callback. */
static void conn_close(struct conn *c)
{
    if (c->closing)
        return;
    c->closing = 1;
    /* The owner drops its references (watches) now, while the connection still exists. */
    if (c->srv->handlers.conn_closed)
        c->srv->handlers.conn_closed(c->srv->handlers.data, c);
    uv_close(&c->h.handle, conn_on_close);
}

/* ---- output ---- */

/* The connection's input runs on the loop's next turn (on_resume_idle), as that of one that
 * yielded the loop. */
static void conn_defer(struct conn *c)
{
    c->deferred = 1;
    if (uv_idle_start(&c->srv->resume_idle, on_resume_idle) < 0)
        conn_close(c); /* nothing would feed it again */
}

/* Output went out: a connection that stopped reading over CONN_OUTPUT_HIGH reads again once
 * its client has read it down to CONN_OUTPUT_LOW. Its requests run on the loop's next turn,
 * not here, inside a flush or a write callback. One that waits for a reserved answer is
 * resumed by that answer (conn_unhold). */
static void output_drained(struct conn *c)
{
    if (!c->output_paused || c->closing ||
        c->unsent > CONN_OUTPUT_LOW(c->srv->cfg->limits.max_output))
        return;
    c->output_paused = 0;
    if (!c->held)
        conn_defer(c);
}

/* The write in flight is over (written, failed or never started): its lines go. */
static void inflight_release(struct conn *c)
{
    size_t i;
    for (i = 0; i < c->ninflight; i++) {
        c->unsent -= c->inflight[i]->len;
        free(c->inflight[i]->buf);
        free(c->inflight[i]);
    }
    c->ninflight = 0;
    c->writing = 0;
    conn_account(c);
    output_drained(c);
}

static void on_write(uv_write_t *req, int status)
{
    struct conn *c = req->data;
    inflight_release(c);
    if (c->closing)
        return; /* cancelled by uv_close: the close callback frees the rest */
    if (status < 0) {
        conn_close(c);
        return;
    }
    conn_flush(c); /* and lingers once everything is out, if the connection is to end */
}

/* The lines of a write the socket took whole go (as inflight_release does for a uv_write). */
static void lines_written(struct conn *c, struct conn_line **lines, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        c->unsent -= lines[i]->len;
        free(lines[i]->buf);
        free(lines[i]);
    }
    conn_account(c);
    output_drained(c);
}

/* Writes what queued up, unless a write is in flight. The socket is offered the lines at once
 * (uv_try_write): a peer that reads its answers takes them whole, with no write request, no
 * callback and no change to the loop's interest in the socket (one epoll_ctl per answer
 * otherwise). What it does not take goes in a uv_write, behind which the rest queues. While
 * a read's requests are being handled (c->feeding) the answers only queue: conn_feed flushes
 * them together when it is done, one write for all of them. */
static void conn_flush(struct conn *c)
{
    uv_buf_t bufs[CONN_WRITE_BATCH];
    struct conn_line *lines[CONN_WRITE_BATCH];
    int rc;

    while (!c->writing && !c->closing && !c->feeding && c->queue && !c->queue->reserved) {
        size_t n = 0, total = 0, done, i = 0;
        /* a reserved place holds back what comes after it */
        while (c->queue && !c->queue->reserved && n < CONN_WRITE_BATCH) {
            struct conn_line *l = c->queue;
            c->queue = l->next;
            l->next = NULL;
            lines[n] = l;
            bufs[n] = uv_buf_init(l->buf, (unsigned)l->len);
            total += l->len;
            n++;
        }
        if (!c->queue)
            c->queue_tail = &c->queue;
        rc = uv_try_write(&c->h.stream, bufs, (unsigned)n);
        if (rc == UV_EAGAIN || rc == UV_ENOSYS)
            rc = 0;
        if (rc >= 0 && (size_t)rc == total) {
            lines_written(c, lines, n);
            continue;
        }
        if (rc >= 0) {
            /* The socket took part: the rest of the first lines it did not finish goes in
             * the write (the lines stay ours until on_write). */
            for (done = (size_t)rc; done >= bufs[i].len; i++)
                done -= bufs[i].len;
            bufs[i].base += done;
            bufs[i].len -= done;
            memcpy(c->inflight, lines, n * sizeof *lines);
            c->ninflight = n;
            c->writing = 1;
            c->write_req.data = c;
            /* uv_write copies the bufs array; the lines stay ours until on_write. */
            rc = uv_write(&c->write_req, &c->h.stream, bufs + i, (unsigned)(n - i), on_write);
        }
        if (rc < 0) {
            fprintf(stderr, "meshtuned: closing a connection: write: %s\n", uv_strerror(rc));
            if (!c->writing) {
                memcpy(c->inflight, lines, n * sizeof *lines);
                c->ninflight = n;
            }
            inflight_release(c);
            conn_close(c);
            return;
        }
    }
    if (!c->writing && !c->queue && c->close_after_write && !c->closing && !c->feeding)
        conn_linger(c);
}

/* Appends a line (stolen) to the output, past any limit; 0, or -1 when it could not be
 * queued (the line is freed and the connection closed). */
static int conn_queue(struct conn *c, char *line, size_t len)
{
    struct conn_line *l;
    if (c->closing || c->lingering) {
        free(line);
        return -1;
    }
    l = malloc(sizeof(*l));
    if (!l) {
        fprintf(stderr, "meshtuned: closing a connection: out of memory for its output\n");
        free(line);
        conn_close(c);
        return -1;
    }
    l->next = NULL;
    l->buf = line;
    l->len = len;
    l->conn = c;
    l->reserved = 0;
    if (!c->queue_tail)
        c->queue_tail = &c->queue;
    *c->queue_tail = l;
    c->queue_tail = &l->next;
    c->unsent += len;
    conn_account(c);
    conn_flush(c);
    return 0;
}

void conn_send_last(struct conn *c, char *line, size_t len)
{
    /* When not even the reason could be built (line NULL), the connection still ends. */
    if (line && conn_queue(c, line, len) < 0)
        return;
    c->close_after_write = 1;
    c->ended = 1;
    detach_reserved(c);
    /* Its input is discarded from now on: the partial line need not be kept. */
    rpc_framer_free(&c->framer);
    rpc_framer_init(&c->framer, c->srv->cfg->limits.max_line);
    conn_account(c);
    if (!c->writing && !c->queue)
        conn_linger(c);
}

/* A -32002 line for `id` (borrowed; NULL: null) with data {limit, max[, size]} (size 0: left
 * out). NULL when out of memory: never the line without its data. */
static char *limit_line(const json_t *id, const char *message, const char *limit, size_t max,
                        size_t size, size_t *len)
{
    json_t *data = json_pack("{s:s, s:I}", "limit", limit, "max", (json_int_t)max);
    if (data && size && json_object_set_new(data, "size", json_integer((json_int_t)size)) < 0) {
        json_decref(data);
        data = NULL;
    }
    return data ? rpc_error_line(id, RPC_LIMIT_EXCEEDED, message, data, len) : NULL;
}

/* conn_send_last of one -32002 line (id null) with data {limit, max}. */
static void conn_refuse(struct conn *c, const char *limit, size_t max, const char *message)
{
    size_t n = 0;
    /* The line first, then its length: both as one call's arguments would read n in an
     * unspecified order (gcc reads it first, and sent nothing). */
    char *line = limit_line(NULL, message, limit, max, 0, &n);
    fprintf(stderr, "meshtuned: closing a connection: %s\n", message);
    conn_send_last(c, line, n);
}

static void refuse_memory(struct conn *c)
{
    char msg[160];
    snprintf(msg, sizeof msg, "the daemon's connections would hold more than %zu bytes "
                              "(limits.max_memory)", c->srv->cfg->limits.max_memory);
    conn_refuse(c, "max_memory", c->srv->cfg->limits.max_memory, msg);
}

/* Whether `len` more bytes may be queued: an answer to a request, or a line the client did
 * not ask for by a request (a job.watch event). If not, the connection has been dealt with
 * (closed, or refused over max_memory) and 0 is returned. */
static int conn_may_queue(struct conn *c, size_t len, int answer)
{
    if (c->closing || c->lingering || c->ended)
        return 0;
    if (!answer && c->unsent + len > c->srv->cfg->limits.max_output) {
        /* Answers are bounded by reading no more requests (CONN_OUTPUT_HIGH); events are not,
         * and a watcher that stopped reading must not grow the daemon without bound. */
        fprintf(stderr, "meshtuned: closing a connection that does not read its output "
                        "(%zu bytes queued, limits.max_output %zu)\n", c->unsent,
                c->srv->cfg->limits.max_output);
        conn_close(c);
        return 0;
    }
    if (over_budget(c, len)) {
        refuse_memory(c);
        return 0;
    }
    return 1;
}

static void conn_put(struct conn *c, char *line, size_t len, int answer)
{
    if (!line)
        return;
    if (!conn_may_queue(c, len, answer)) {
        free(line);
        return;
    }
    conn_queue(c, line, len);
}

void conn_send(struct conn *c, char *line, size_t len)
{
    conn_put(c, line, len, 0);
}

/* An answer larger than max_output becomes the -32002 error answer to the same id (*line
 * replaced). Returns 0, or -1 when that line cannot be built (*line NULL then). */
static int answer_fit(struct conn *c, const json_t *id, char **line, size_t *len)
{
    size_t max = c->srv->cfg->limits.max_output;
    char msg[160];
    if (!*line || *len <= max)
        return 0;
    free(*line);
    snprintf(msg, sizeof msg, "the answer (%zu bytes) exceeds the %zu-byte output limit", *len,
             max);
    *line = limit_line(id, msg, "max_output", max, *len, len);
    return *line ? 0 : -1;
}

void conn_send_answer(struct conn *c, const json_t *id, char *line, size_t len)
{
    if (answer_fit(c, id, &line, &len) < 0) {
        conn_close(c); /* the client would wait forever for its answer */
        return;
    }
    conn_put(c, line, len, 1);
}

struct conn_line *conn_reserve(struct conn *c)
{
    struct conn_line *l;
    if (c->closing || c->lingering || c->ended || !(l = calloc(1, sizeof(*l))))
        return NULL;
    l->conn = c;
    l->reserved = 1;
    l->holds = 1;
    c->held++;
    if (!c->queue_tail)
        c->queue_tail = &c->queue;
    *c->queue_tail = l;
    c->queue_tail = &l->next;
    return l;
}

static void conn_feed(struct conn *c, const char *data, size_t n);

/* The input kept in c->pending runs, and reading goes on unless the connection is held again
 * or yields the loop again. Not from inside conn_feed, whose loop goes on itself. */
static void conn_resume(struct conn *c)
{
    char *pending = c->pending;
    if (c->held || c->closing || c->feeding)
        return;
    c->deferred = 0;
    if (c->output_paused)
        return; /* output_drained defers it again */
    if (c->ended) {
        /* Its last line is queued (shutting down, a limit): what it sent is discarded, and
         * reading is the linger's (conn_linger). */
        free(pending);
        c->pending = NULL;
        c->npending = 0;
        conn_account(c);
        return;
    }
    c->pending = NULL;
    if (pending)
        conn_feed(c, pending, c->npending);
    free(pending);
    if (!c->pending)
        c->npending = 0;
    conn_account(c);
    if (!c->held && !c->deferred && !c->output_paused && !c->closing && c->read_stopped) {
        c->read_stopped = 0;
        if (uv_read_start(&c->h.stream, on_alloc, on_read) < 0)
            conn_close(c);
    }
}

/* A reserved answer is in: the requests read meanwhile run (conn_resume). */
static void conn_unhold(struct conn *c)
{
    if (--c->held > 0)
        return;
    conn_resume(c);
}

/* The loop's turn for the connections that yielded it: each runs its next share. */
static void on_resume_idle(uv_idle_t *h)
{
    struct server *s = h->data;
    struct conn *c, *next;
    int again = 0;
    for (c = s->conns; c; c = next) {
        next = c->next; /* a connection closed here is freed later, in its close callback */
        if (!c->deferred)
            continue;
        conn_resume(c);
        again |= c->deferred;
    }
    if (!again)
        uv_idle_stop(&s->resume_idle);
}

void conn_reserved_send(struct conn_line *l, const json_t *id, char *line, size_t len)
{
    struct conn *c = l->conn;
    struct conn_line **p;
    int ok;
    if (!c) { /* the connection ended meanwhile */
        free(line);
        free(l);
        return;
    }
    ok = answer_fit(c, id, &line, &len) == 0 && line;
    if (ok && (ok = conn_may_queue(c, len, 1))) {
        int holds = l->holds; /* a write the socket takes at once frees l */
        l->buf = line;
        l->len = len;
        l->reserved = 0;
        c->unsent += len;
        conn_account(c);
        conn_flush(c);
        if (holds && !c->closing)
            conn_unhold(c);
        return;
    }
    /* Not deliverable: the place goes, and a connection that waits for it ends. */
    free(line);
    if (!l->conn) { /* detached by conn_may_queue's refusal */
        free(l);
        return;
    }
    for (p = &c->queue; *p && *p != l; p = &(*p)->next)
        ;
    if (*p)
        *p = l->next;
    if (c->queue_tail == &l->next)
        c->queue_tail = p;
    free(l);
    if (!c->closing)
        conn_close(c);
}

int conn_authenticated(const struct conn *c)
{
    return c->authed;
}

int conn_needs_auth(const struct conn *c)
{
    return c->needs_auth;
}

void conn_set_authenticated(struct conn *c)
{
    c->authed = 1;
}

void conn_close_after_write(struct conn *c)
{
    /* Only marked here: the request being handled still has its answer to send. handle_line
     * ends a marked connection with nothing queued; on_write ends it once flushed. */
    c->close_after_write = 1;
}

void conn_set_watching(struct conn *c, int watching)
{
    c->watching = watching;
}

void **conn_user(struct conn *c)
{
    return &c->user;
}

/* ---- lingering ---- */

static void conn_deadlines(uv_timer_t *t);

/* Has the server's timer fire at `at` (uv_now) at the latest. */
static void conn_timer_at(struct server *s, uint64_t at)
{
    uint64_t now = uv_now(s->loop);
    if (!s->linger_timer_open)
        return;
    if (uv_is_active((uv_handle_t *)&s->linger_timer) && s->timer_due <= at)
        return;
    s->timer_due = at;
    if (uv_timer_start(&s->linger_timer, conn_deadlines, at > now ? at - now : 0, 0) < 0) {
        /* Without the timer nothing would end them: end them now. */
        struct conn *c, *nc;
        for (c = s->conns; c; c = nc) {
            nc = c->next;
            if (c->lingering || (c->auth_until && !c->authed))
                conn_close(c);
        }
    }
}

/* A connection that needed a token and sent none in time: one -32001 line, then it ends. */
static void conn_auth_expired(struct conn *c)
{
    char msg[160];
    size_t n = 0;
    char *line;
    snprintf(msg, sizeof msg, "unauthorized: no auth request within %zu ms of connecting "
             "(limits.auth_timeout_ms); closing the connection",
             c->srv->cfg->limits.auth_timeout_ms);
    c->auth_until = 0;
    fprintf(stderr, "meshtuned: closing a connection: %s\n", msg);
    line = rpc_error_line(NULL, RPC_UNAUTHORIZED, msg, NULL, &n);
    conn_send_last(c, line, n);
}

/* The server's deadlines: closes lingering connections whose time is up, refuses those that
 * did not authenticate in time; rearms the timer for the next deadline. */
static void conn_deadlines(uv_timer_t *t)
{
    struct server *s = t->data;
    uint64_t now = uv_now(s->loop), next = 0, at;
    struct conn *c, *nc;
    for (c = s->conns; c; c = nc) {
        nc = c->next;
        if (c->closing)
            continue;
        if (!c->lingering && !c->ended && c->auth_until && !c->authed && now >= c->auth_until)
            conn_auth_expired(c);
        if (c->closing)
            continue;
        if (c->lingering) {
            if (now >= c->linger_until) {
                conn_close(c);
                continue;
            }
            at = c->linger_until;
        } else if (c->auth_until && !c->authed && !c->ended) {
            at = c->auth_until;
        } else {
            continue;
        }
        if (!next || at < next)
            next = at;
    }
    if (next)
        conn_timer_at(s, next);
}

static void on_shutdown(uv_shutdown_t *req, int status)
{
    struct conn *c = req->data;
    if (status < 0)
        conn_close(c); /* the peer is gone already */
}

/* Its output is flushed: end the connection without a reset (see the top). */
static void conn_linger(struct conn *c)
{
    struct server *s = c->srv;
    if (c->closing || c->lingering)
        return;
    c->lingering = 1;
    c->linger_until = uv_now(s->loop) + LINGER_MS;
    c->shutdown_req.data = c;
    if (!uv_is_readable(&c->h.stream) ||
        (uv_read_start(&c->h.stream, on_alloc, on_read) < 0 && !uv_is_active(&c->h.handle)) ||
        uv_shutdown(&c->shutdown_req, &c->h.stream, on_shutdown) < 0 || !s->linger_timer_open) {
        conn_close(c);
        return;
    }
    conn_timer_at(s, c->linger_until);
}

/* ---- input ---- */

/* Reads go into the server's one buffer (server_int.h), allocated once: a buffer of this size
 * from malloc and back per read cost more than the rest of a short request. Should libuv ever
 * ask again before the read is handled, that read gets a buffer of its own. */
static void on_alloc(uv_handle_t *h, size_t suggested, uv_buf_t *buf)
{
    struct server *s = ((struct conn *)h->data)->srv;
    (void)suggested;
    if (!s->read_buf_busy && (s->read_buf || (s->read_buf = malloc(READ_CHUNK)))) {
        s->read_buf_busy = 1;
        buf->base = s->read_buf;
    } else {
        buf->base = malloc(READ_CHUNK);
    }
    buf->len = buf->base ? READ_CHUNK : 0;
}

static void read_buf_release(struct server *s, const uv_buf_t *buf)
{
    if (buf->base && buf->base == s->read_buf)
        s->read_buf_busy = 0;
    else
        free(buf->base);
}

static void handle_line(struct conn *c, const char *line, size_t len)
{
    struct server_handlers *h = &c->srv->handlers;
    struct rpc_request req;
    struct rpc_error e;
    size_t outlen = 0;
    char *out;

    memset(&e, 0, sizeof(e));
    c->active_at = uv_now(c->srv->loop);
    if (rpc_request_decode(line, len, &req, &e) != 0) {
        out = rpc_error_line_from(req.has_id ? req.id : NULL, &e, &outlen);
        conn_send_answer(c, req.has_id ? req.id : NULL, out, outlen);
        if (!out)
            conn_close(c);
        rpc_request_free(&req);
        return;
    }
    if (h->dispatch(h->data, c, &req) < 0 && req.has_id) {
        /* Out of memory: say so, or end the connection, whose client would otherwise wait
         * for an answer that never comes. */
        rpc_error_set(&e, RPC_INTERNAL_ERROR, NULL, "out of memory");
        out = rpc_error_line_from(req.id, &e, &outlen);
        if (out)
            conn_put(c, out, outlen, 1);
        else
            conn_close(c);
    }
    rpc_request_free(&req);
    if (c->close_after_write && !c->writing && !c->queue)
        conn_linger(c);
}

/* Keeps data[0..n) in c->pending, to be fed later (conn_resume), and stops reading; -1 (the
 * connection closed) when out of memory. */
static int conn_keep(struct conn *c, const char *data, size_t n)
{
    if (!(c->pending = malloc(n))) {
        fprintf(stderr, "meshtuned: closing a connection: out of memory for its input\n");
        conn_close(c);
        return -1;
    }
    memcpy(c->pending, data, n);
    c->npending = n;
    if (!c->read_stopped && uv_read_stop(&c->h.stream) == 0)
        c->read_stopped = 1;
    return 0;
}

/* Handles the requests in `data`, in order. While an answer the connection's requests wait
 * for is reserved (conn_reserve), what is left is kept in c->pending and reading stops; so it
 * is when the requests handled have taken their share of the loop (CONN_FEED_NS), and the
 * rest runs on the loop's next turn (on_resume_idle). */
static void conn_feed(struct conn *c, const char *data, size_t n)
{
    const struct daemon_limits *lim = &c->srv->cfg->limits;
    uint64_t start = uv_hrtime();
    unsigned lines = 0;
    size_t off = 0;

    c->feeding = 1;
    while (off < n && !c->closing && !c->close_after_write) {
        const char *line;
        size_t linelen, used, before = c->framer.line.cap;
        int r;
        if (c->held) {
            conn_keep(c, data + off, n - off);
            break;
        }
        if (c->unsent >= CONN_OUTPUT_HIGH(lim->max_output)) {
            /* Its client reads its answers slower than it asks: no more requests until it
             * has read them (output_drained), and meanwhile the others are served. */
            if (conn_keep(c, data + off, n - off) == 0)
                c->output_paused = 1;
            break;
        }
        if (lines > 0 && (lines >= CONN_FEED_LINES || uv_hrtime() - start >= CONN_FEED_NS)) {
            if (conn_keep(c, data + off, n - off) == 0)
                conn_defer(c);
            break;
        }
        r = rpc_framer_next(&c->framer, data + off, n - off, &used, &line, &linelen);
        off += used;
        if (r < 0) {
            fprintf(stderr, "meshtuned: closing a connection: out of memory for its input\n");
            conn_close(c);
            break;
        }
        conn_account(c);
        if (c->framer.line.cap > before && c->srv->mem > lim->max_memory) {
            refuse_memory(c);
            break;
        }
        if (r == RPC_FRAME_LINE) {
            handle_line(c, line, linelen);
            lines++;
        } else if (r == RPC_FRAME_TOO_LONG) {
            char msg[128];
            size_t k = 0;
            char *out;
            snprintf(msg, sizeof msg, "request line exceeds %zu bytes", lim->max_line);
            out = limit_line(NULL, msg, "max_line", lim->max_line, 0, &k);
            if (!out) {
                conn_close(c); /* its client would wait for an answer that never comes */
                break;
            }
            conn_put(c, out, k, 1);
        } else if (used == 0) {
            break;
        }
    }
    c->feeding = 0;
    conn_flush(c); /* the answers to this read's requests, together */
}

static void on_read(uv_stream_t *stream, ssize_t nread, const uv_buf_t *buf)
{
    struct conn *c = stream->data;

    if (nread < 0 || c->lingering) {
        /* A lingering connection's input is read only to be discarded (see the top). */
        read_buf_release(c->srv, buf);
        if (nread == UV_ENOBUFS) /* on_alloc had no memory */
            fprintf(stderr, "meshtuned: closing a connection: out of memory for its input\n");
        if (nread < 0)
            conn_close(c);
        return;
    }
    conn_feed(c, buf->base, (size_t)nread);
    read_buf_release(c->srv, buf);
    if (!c->closing) {
        /* A large line is done with: its buffer goes back (proto/rpc.h). */
        rpc_framer_shrink(&c->framer);
        conn_account(c);
    }
}

int conn_accept(struct listener *l, uv_stream_t *server_stream)
{
    struct server *s = l->srv;
    const struct daemon_limits *lim = &s->cfg->limits;
    struct conn *c = calloc(1, sizeof(*c));
    int rc;

    if (!c)
        return UV_ENOMEM;
    c->srv = s;
    c->needs_auth = l->needs_auth;
    c->queue_tail = &c->queue;
    rc = l->is_tcp ? uv_tcp_init(s->loop, &c->h.tcp) : uv_pipe_init(s->loop, &c->h.pipe, 0);
    if (rc < 0) { /* cannot fail on Unix (no socket yet): treated as no memory */
        free(c);
        return UV_ENOMEM;
    }
    c->h.handle.data = c;
    c->next = s->conns;
    if (s->conns)
        s->conns->prev = c;
    s->conns = c;
    s->nconns++;
    rpc_framer_init(&c->framer, lim->max_line);
    conn_account(c);
    if ((rc = uv_accept(server_stream, &c->h.stream)) < 0) {
        fprintf(stderr, "meshtuned: accepting a connection: %s\n", uv_strerror(rc));
        conn_close(c);
        return rc == UV_ENOMEM ? UV_EIO : rc; /* not for the refuse handle: it was taken */
    }
    c->active_at = uv_now(s->loop);
    if (s->nconns > 2 * lim->max_connections) {
        /* As many again are ending (told why, lingering): a client connecting in a loop
         * gets no line and no linger, which would let it hold file descriptors without
         * bound. */
        fprintf(stderr, "meshtuned: closing a connection at once: %zu connections are open or "
                        "ending (limits.max_connections %zu)\n", s->nconns - 1,
                lim->max_connections);
        conn_close(c);
        return 0;
    }
    slots_identify(c, l->is_tcp);
    if (slots_taken(s, c) >= lim->max_connections) {
        char msg[320];
        struct conn *v = slots_victim(s, c, msg, sizeof msg);
        if (!v) {
            snprintf(msg, sizeof msg, "too many connections (limit %zu)", lim->max_connections);
            conn_refuse(c, "max_connections", lim->max_connections, msg);
            return 0;
        }
        conn_refuse(v, "max_connections", lim->max_connections, msg);
    }
    if (s->mem > lim->max_memory) {
        refuse_memory(c);
        return 0;
    }
    if (l->is_tcp)
        (void)uv_tcp_nodelay(&c->h.tcp, 1); /* latency only: a failure changes no answer */
    if ((rc = uv_read_start(&c->h.stream, on_alloc, on_read)) < 0) {
        fprintf(stderr, "meshtuned: reading a connection: %s\n", uv_strerror(rc));
        conn_close(c);
        return 0;
    }
    if (c->needs_auth) {
        /* Without the token a connection may not hold its slot for long (conn_deadlines). */
        c->auth_until = uv_now(s->loop) + lim->auth_timeout_ms;
        conn_timer_at(s, c->auth_until);
    }
    return 0;
}
