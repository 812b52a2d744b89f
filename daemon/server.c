/* server.c: listeners and connections (server.h).
 *
 * Lifetime rules, libuv style: a connection is freed only in its close callback, never from
 * inside one of its own callbacks; a request handler that wants the connection gone marks it
 * (conn_close_after_write) and the server closes it once its output is flushed. Every buffer a
 * peer can grow is bounded: the framer holds at most max_line bytes, and output that a peer
 * does not read is capped at max_output, past which the connection is closed.
 *
 * A connection the server ends on its own account (over max_connections, shutting down) gets
 * its last line delivered: closing a socket whose peer has sent data we never read makes the
 * kernel answer with a reset, and a reset can destroy the line in the peer's buffer before it
 * is read. So such a connection "lingers": its output is flushed, its write side shut down
 * (FIN), and what the peer still sends is read and discarded until it closes, for at most
 * LINGER_MS, then it is closed.
 */
#include "server.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../proto/rpc.h"
#include "config.h"
#include "methods.h"

#define LINGER_MS 2000

struct listener {
    union {
        uv_tcp_t tcp;
        uv_pipe_t pipe;
        uv_handle_t handle;
        uv_stream_t stream;
    } h;
    struct server *srv;
    int needs_auth;
    int is_tcp;
};

struct conn {
    union {
        uv_tcp_t tcp;
        uv_pipe_t pipe;
        uv_handle_t handle;
        uv_stream_t stream;
    } h;
    struct server *srv;
    struct rpc_framer framer;
    int needs_auth, authed;
    int closing;          /* uv_close called */
    int close_after_write;
    int lingering;        /* shut down after its last line; reads are discarded */
    uint64_t linger_until;  /* uv_now deadline of a lingering connection */
    uv_shutdown_t shutdown_req;
    size_t unsent;        /* bytes handed to uv_write and not yet written */
    void *user;
    struct conn *prev, *next;
};

struct server {
    uv_loop_t *loop;
    const struct daemon_config *cfg;
    struct methods *m;
    struct listener *listeners;
    size_t nlisteners;
    size_t open_listeners;
    struct conn *conns;
    size_t nconns;
    int port;
    int closing;
    uv_timer_t linger_timer; /* closes lingering connections past their deadline */
    int linger_timer_open;
    void (*closed_cb)(void *data);
    void *closed_data;
    void (*conn_hook)(struct conn *c, void *data);
    void *conn_hook_data;
};

struct write_req {
    uv_write_t req;
    char *buf;
    size_t len;
};

static void linger_timer_closed(uv_handle_t *h)
{
    struct server *s = h->data;
    s->linger_timer_open = 0;
    if (s->closing && s->open_listeners == 0 && s->nconns == 0 && s->closed_cb) {
        void (*cb)(void *) = s->closed_cb;
        s->closed_cb = NULL;
        cb(s->closed_data);
    }
}

static void maybe_closed(struct server *s)
{
    if (s->closing && s->open_listeners == 0 && s->nconns == 0 && s->linger_timer_open) {
        if (!uv_is_closing((uv_handle_t *)&s->linger_timer))
            uv_close((uv_handle_t *)&s->linger_timer, linger_timer_closed);
        return;
    }
    if (s->closing && s->open_listeners == 0 && s->nconns == 0 && s->closed_cb) {
        void (*cb)(void *) = s->closed_cb;
        s->closed_cb = NULL;
        cb(s->closed_data);
    }
}

/* ---- connections ---- */

static void conn_on_close(uv_handle_t *h)
{
    struct conn *c = h->data;
    struct server *s = c->srv;
    if (c->prev)
        c->prev->next = c->next;
    else
        s->conns = c->next;
    if (c->next)
        c->next->prev = c->prev;
    s->nconns--;
    rpc_framer_free(&c->framer);
    free(c);
    maybe_closed(s);
}

static void conn_close(struct conn *c)
{
    if (c->closing)
        return;
    c->closing = 1;
    /* Methods drop their references (watches) now, while the connection still exists. */
    if (c->srv->conn_hook)
        c->srv->conn_hook(c, c->srv->conn_hook_data);
    uv_close(&c->h.handle, conn_on_close);
}

static void conn_linger(struct conn *c);

static void on_write(uv_write_t *req, int status)
{
    struct write_req *w = (struct write_req *)req;
    struct conn *c = req->data;
    c->unsent -= w->len;
    free(w->buf);
    free(w);
    if (status < 0)
        conn_close(c);
    else if (c->close_after_write && c->unsent == 0)
        conn_linger(c);
}

void conn_send(struct conn *c, char *line, size_t len)
{
    struct write_req *w;
    uv_buf_t b;

    if (!line)
        return;
    if (c->closing || c->lingering) {
        free(line);
        return;
    }
    if (c->unsent + len > c->srv->cfg->limits.max_output) {
        /* A peer that stopped reading must not grow the daemon without bound. */
        fprintf(stderr, "meshtuned: closing a connection that does not read its output "
                        "(%zu bytes queued)\n", c->unsent);
        free(line);
        conn_close(c);
        return;
    }
    w = malloc(sizeof(*w));
    if (!w) {
        free(line);
        conn_close(c);
        return;
    }
    w->buf = line;
    w->len = len;
    w->req.data = c;
    b = uv_buf_init(line, (unsigned)len);
    c->unsent += len;
    if (uv_write(&w->req, &c->h.stream, &b, 1, on_write) < 0) {
        c->unsent -= len;
        free(line);
        free(w);
        conn_close(c);
    }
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
     * closes a marked connection with nothing queued; on_write closes it once flushed. */
    c->close_after_write = 1;
}

void **conn_user(struct conn *c)
{
    return &c->user;
}

void server_set_conn_closed_hook(struct server *s, void (*hook)(struct conn *c, void *data),
                                 void *data)
{
    s->conn_hook = hook;
    s->conn_hook_data = data;
}

size_t server_connections(const struct server *s)
{
    return s->nconns;
}

static void on_linger_timer(uv_timer_t *t)
{
    struct server *s = t->data;
    uint64_t now = uv_now(s->loop), next = 0;
    struct conn *c, *nc;
    for (c = s->conns; c; c = nc) {
        nc = c->next;
        if (!c->lingering || c->closing)
            continue;
        if (now >= c->linger_until)
            conn_close(c);
        else if (!next || c->linger_until < next)
            next = c->linger_until;
    }
    if (next)
        uv_timer_start(&s->linger_timer, on_linger_timer, next - now, 0);
}

static void on_shutdown(uv_shutdown_t *req, int status)
{
    struct conn *c = req->data;
    if (status < 0)
        conn_close(c); /* the peer is gone already */
}

static void on_alloc(uv_handle_t *h, size_t suggested, uv_buf_t *buf);
static void on_read(uv_stream_t *stream, ssize_t nread, const uv_buf_t *buf);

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
    if (!uv_is_active((uv_handle_t *)&s->linger_timer))
        uv_timer_start(&s->linger_timer, on_linger_timer, LINGER_MS, 0);
}

static void on_alloc(uv_handle_t *h, size_t suggested, uv_buf_t *buf)
{
    (void)h;
    (void)suggested;
    /* One read at a time per connection; the framer copies what it keeps. */
    buf->base = malloc(65536);
    buf->len = buf->base ? 65536 : 0;
}

static void handle_line(struct conn *c, const char *line, size_t len)
{
    struct rpc_request req;
    struct rpc_error e;
    size_t outlen = 0;
    char *out;

    memset(&e, 0, sizeof(e));
    if (rpc_request_decode(line, len, &req, &e) != 0) {
        out = rpc_error_line_from(req.has_id ? req.id : NULL, &e, &outlen);
        conn_send(c, out, outlen);
        rpc_request_free(&req);
        return;
    }
    out = methods_dispatch(c->srv->m, c, &req, &outlen);
    if (out && req.has_id)
        conn_send(c, out, outlen);
    else
        free(out); /* a notification gets no answer, not even an error */
    rpc_request_free(&req);
    if (c->close_after_write && c->unsent == 0)
        conn_linger(c);
}

static void on_read(uv_stream_t *stream, ssize_t nread, const uv_buf_t *buf)
{
    struct conn *c = stream->data;
    size_t off = 0;

    if (nread < 0 || c->lingering) {
        /* A lingering connection's input is read only to be discarded (see the top). */
        free(buf->base);
        if (nread < 0)
            conn_close(c);
        return;
    }
    while (off < (size_t)nread && !c->closing && !c->close_after_write) {
        const char *line;
        size_t linelen, used;
        int r = rpc_framer_next(&c->framer, buf->base + off, (size_t)nread - off, &used, &line,
                                &linelen);
        off += used;
        if (r < 0) {
            conn_close(c);
            break;
        }
        if (r == RPC_FRAME_LINE) {
            handle_line(c, line, linelen);
        } else if (r == RPC_FRAME_TOO_LONG) {
            char msg[128];
            size_t n;
            char *out;
            snprintf(msg, sizeof msg, "request line exceeds %zu bytes",
                     c->srv->cfg->limits.max_line);
            out = rpc_error_line(NULL, RPC_LIMIT_EXCEEDED, msg,
                                 json_pack("{s:s, s:I}", "limit", "max_line", "max",
                                           (json_int_t)c->srv->cfg->limits.max_line),
                                 &n);
            conn_send(c, out, n);
        } else if (used == 0) {
            break;
        }
    }
    free(buf->base);
}

static void on_connection(uv_stream_t *server, int status)
{
    struct listener *l = server->data;
    struct server *s = l->srv;
    struct conn *c;
    int rc;

    if (status < 0 || s->closing)
        return;
    c = calloc(1, sizeof(*c));
    if (!c)
        return;
    c->srv = s;
    c->needs_auth = l->needs_auth;
    if (l->is_tcp)
        rc = uv_tcp_init(s->loop, &c->h.tcp);
    else
        rc = uv_pipe_init(s->loop, &c->h.pipe, 0);
    if (rc < 0) {
        free(c);
        return;
    }
    c->h.handle.data = c;
    c->next = s->conns;
    if (s->conns)
        s->conns->prev = c;
    s->conns = c;
    s->nconns++;
    if (rpc_framer_init(&c->framer, s->cfg->limits.max_line) < 0 ||
        uv_accept(server, &c->h.stream) < 0) {
        conn_close(c);
        return;
    }
    if (s->nconns > s->cfg->limits.max_connections) {
        size_t n;
        char msg[96];
        snprintf(msg, sizeof msg, "too many connections (limit %zu)",
                 s->cfg->limits.max_connections);
        /* The line first, then its length: both as conn_send's arguments would read n in an
         * unspecified order (gcc reads it first, and sent nothing). */
        char *line = rpc_error_line(NULL, RPC_LIMIT_EXCEEDED, msg,
                                    json_pack("{s:s, s:I}", "limit", "max_connections", "max",
                                              (json_int_t)s->cfg->limits.max_connections),
                                    &n);
        conn_send(c, line, n);
        conn_close_after_write(c);
        return;
    }
    if (l->is_tcp)
        uv_tcp_nodelay(&c->h.tcp, 1);
    if (uv_read_start(&c->h.stream, on_alloc, on_read) < 0)
        conn_close(c);
}

/* ---- listeners ---- */

static int listen_tcp(struct server *s, struct listener *l, const char *addr, char *err,
                      size_t errlen)
{
    char host[256];
    const char *colon = strrchr(addr, ':');
    struct sockaddr_storage ss;
    int port, rc;
    size_t hl;

    if (!colon || colon == addr || !colon[1]) {
        snprintf(err, errlen, "listen %s: expected HOST:PORT or unix:PATH", addr);
        return UV_EINVAL;
    }
    hl = (size_t)(colon - addr);
    if (hl >= sizeof host) {
        snprintf(err, errlen, "listen %s: host too long", addr);
        return UV_EINVAL;
    }
    memcpy(host, addr, hl);
    host[hl] = '\0';
    if (host[0] == '[' && hl > 2 && host[hl - 1] == ']') {
        memmove(host, host + 1, hl - 2);
        host[hl - 2] = '\0';
    }
    if (!strcmp(host, "localhost"))
        strcpy(host, "127.0.0.1");
    {
        char *end;
        long v;
        errno = 0;
        v = strtol(colon + 1, &end, 10);
        if (errno || *end || end == colon + 1 || v < 0 || v > 65535 || colon[1] == '+' ||
            colon[1] == '-' || colon[1] == ' ') {
            snprintf(err, errlen, "listen %s: the port must be a number 0..65535 (0: any free "
                     "port), not '%s'", addr, colon + 1);
            return UV_EINVAL;
        }
        port = (int)v;
    }
    if (uv_ip4_addr(host, port, (struct sockaddr_in *)&ss) != 0 &&
        uv_ip6_addr(host, port, (struct sockaddr_in6 *)&ss) != 0) {
        snprintf(err, errlen, "listen %s: '%s' is not an IP address", addr, host);
        return UV_EINVAL;
    }
    if ((rc = uv_tcp_init(s->loop, &l->h.tcp)) < 0)
        return rc;
    l->h.handle.data = l;
    l->is_tcp = 1;
    s->open_listeners++;
    if ((rc = uv_tcp_bind(&l->h.tcp, (struct sockaddr *)&ss, 0)) < 0 ||
        (rc = uv_listen(&l->h.stream, 128, on_connection)) < 0) {
        snprintf(err, errlen, "listen %s: %s", addr, uv_strerror(rc));
        return rc;
    }
    if (!s->port) {
        struct sockaddr_storage bound;
        int len = sizeof bound;
        if (uv_tcp_getsockname(&l->h.tcp, (struct sockaddr *)&bound, &len) == 0)
            s->port = ntohs(bound.ss_family == AF_INET6
                                ? ((struct sockaddr_in6 *)&bound)->sin6_port
                                : ((struct sockaddr_in *)&bound)->sin_port);
    }
    return 0;
}

static int listen_unix(struct server *s, struct listener *l, const char *path, char *err,
                       size_t errlen)
{
    int rc;
    if ((rc = uv_pipe_init(s->loop, &l->h.pipe, 0)) < 0)
        return rc;
    l->h.handle.data = l;
    s->open_listeners++;
    /* A stale socket file from a killed daemon would make bind fail. */
    unlink(path);
    if ((rc = uv_pipe_bind(&l->h.pipe, path)) < 0 ||
        (rc = uv_listen(&l->h.stream, 128, on_connection)) < 0) {
        snprintf(err, errlen, "listen unix:%s: %s", path, uv_strerror(rc));
        return rc;
    }
    return 0;
}

static void listener_on_close(uv_handle_t *h)
{
    struct listener *l = h->data;
    l->srv->open_listeners--;
    maybe_closed(l->srv);
}

int server_start(struct server **out, uv_loop_t *loop, const struct daemon_config *cfg,
                 struct methods *m, char *err, size_t errlen)
{
    struct server *s = calloc(1, sizeof(*s));
    size_t i;
    int rc = 0;

    if (!s)
        return UV_ENOMEM;
    s->loop = loop;
    s->cfg = cfg;
    s->m = m;
    if (uv_timer_init(loop, &s->linger_timer) == 0) {
        s->linger_timer.data = s;
        s->linger_timer_open = 1; /* without it, connections close at once, as before */
    }
    s->listeners = calloc(cfg->nlisten ? cfg->nlisten : 1, sizeof(*s->listeners));
    if (!s->listeners) {
        free(s);
        return UV_ENOMEM;
    }
    *out = s;
    for (i = 0; i < cfg->nlisten; i++) {
        struct listener *l = &s->listeners[i];
        const char *a = cfg->listen[i];
        l->srv = s;
        l->needs_auth = !daemon_config_is_local(a);
        s->nlisteners = i + 1;
        rc = !strncmp(a, "unix:", 5) ? listen_unix(s, l, a + 5, err, errlen)
                                     : listen_tcp(s, l, a, err, errlen);
        if (rc < 0)
            return rc; /* the caller closes the server */
    }
    return 0;
}

int server_port(const struct server *s)
{
    return s->port;
}

void server_stop_listening(struct server *s)
{
    size_t i;
    for (i = 0; i < s->nlisteners; i++)
        if (!uv_is_closing(&s->listeners[i].h.handle) && s->listeners[i].h.handle.type)
            uv_close(&s->listeners[i].h.handle, listener_on_close);
}

void server_close(struct server *s, void (*cb)(void *data), void *data)
{
    struct conn *c, *next;
    s->closing = 1;
    s->closed_cb = cb;
    s->closed_data = data;
    server_stop_listening(s);
    /* Every client learns why its connection ends: one -32006 line (id null), delivered
     * before the connection closes (lingering, at most LINGER_MS). */
    for (c = s->conns; c; c = next) {
        size_t n = 0;
        next = c->next;
        if (c->closing || c->lingering)
            continue;
        char *line = rpc_error_line(NULL, RPC_SHUTTING_DOWN, "the server is shutting down",
                                    NULL, &n);
        conn_send(c, line, n);
        if (c->closing)
            continue;
        conn_close_after_write(c);
        if (c->unsent == 0)
            conn_linger(c);
    }
    maybe_closed(s);
}

void server_free(struct server *s)
{
    free(s->listeners);
    free(s);
}
