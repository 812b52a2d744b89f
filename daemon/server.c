/* server.c: the daemon's listeners (server.h, server_*) — binding the configured addresses,
 * accepting connections (conn.c runs each one), and shutting everything down in order.
 *
 * Accepting never fails silently: libuv stops polling a listener whose connection callback
 * returns without uv_accept, so a connection that cannot be given memory is still accepted
 * (into the listener's `refuse` handle) and closed, and logged, and a failed uv_accept re-arms
 * the listener. Redis's accept handler is the model.
 */
#include "server_int.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "config.h"

#define LISTEN_BACKLOG 128

static void linger_timer_closed(uv_handle_t *h);
static void resume_idle_closed(uv_handle_t *h);

static void maybe_closed(struct server *s)
{
    if (!s->closing || s->open_handles != 0 || s->nconns != 0)
        return;
    if (s->resume_idle_open) {
        if (!uv_is_closing((uv_handle_t *)&s->resume_idle))
            uv_close((uv_handle_t *)&s->resume_idle, resume_idle_closed);
        return;
    }
    if (s->linger_timer_open) {
        /* The timer goes last; its close callback comes back here. */
        if (!uv_is_closing((uv_handle_t *)&s->linger_timer))
            uv_close((uv_handle_t *)&s->linger_timer, linger_timer_closed);
        return;
    }
    if (s->closed_cb) {
        void (*cb)(void *) = s->closed_cb;
        s->closed_cb = NULL;
        cb(s->closed_data);
    }
}

static void resume_idle_closed(uv_handle_t *h)
{
    struct server *s = h->data;
    s->resume_idle_open = 0;
    maybe_closed(s);
}

static void linger_timer_closed(uv_handle_t *h)
{
    struct server *s = h->data;
    s->linger_timer_open = 0;
    maybe_closed(s);
}

void server_conn_gone(struct server *s, struct conn *c)
{
    if (c->prev)
        c->prev->next = c->next;
    else
        s->conns = c->next;
    if (c->next)
        c->next->prev = c->prev;
    s->nconns--;
    maybe_closed(s);
}

/* ---- accepting ---- */

static void on_connection(uv_stream_t *stream, int status);

static void refuse_on_close(uv_handle_t *h)
{
    struct listener *l = h->data;
    struct server *s = l->srv;
    l->refuse_busy = 0;
    s->open_handles--;
    if (l->refuse_waiting && l->open && !uv_is_closing(&l->h.handle)) {
        /* The connection libuv holds for us since the handle was busy: take it now. */
        l->refuse_waiting = 0;
        on_connection(&l->h.stream, 0);
    }
    maybe_closed(s);
}

/* Accepts the pending connection only to close it: there is no memory for a struct conn. */
static void listener_refuse(struct listener *l, uv_stream_t *stream)
{
    struct server *s = l->srv;
    int rc;
    if (l->refuse_busy) {
        /* libuv keeps the connection and pauses the listener until we accept: refuse_on_close
         * does. */
        l->refuse_waiting = 1;
        return;
    }
    rc = l->is_tcp ? uv_tcp_init(s->loop, &l->refuse.tcp)
                   : uv_pipe_init(s->loop, &l->refuse.pipe, 0);
    if (rc < 0) {
        /* Cannot happen on Unix (no allocation, no socket yet); said loudly if it does. */
        fprintf(stderr, "meshtuned: refusing a connection: %s; the listener is paused\n",
                uv_strerror(rc));
        return;
    }
    l->refuse.handle.data = l;
    l->refuse_busy = 1;
    s->open_handles++;
    rc = uv_accept(stream, &l->refuse.stream);
    fprintf(stderr, "meshtuned: out of memory: refusing a connection%s%s\n",
            rc < 0 ? ": accept: " : "", rc < 0 ? uv_strerror(rc) : "");
    uv_close(&l->refuse.handle, refuse_on_close);
}

static void on_connection(uv_stream_t *stream, int status)
{
    struct listener *l = stream->data;
    struct server *s = l->srv;
    int rc;

    if (status < 0) {
        /* libuv's own accept failed (EMFILE is handled inside libuv); it keeps listening. */
        fprintf(stderr, "meshtuned: accept: %s\n", uv_strerror(status));
        return;
    }
    if (s->closing)
        return; /* the listener is being closed with what it holds */
    rc = conn_accept(l, stream);
    if (rc == UV_ENOMEM) {
        listener_refuse(l, stream); /* accepted only to be closed */
    } else if (rc < 0 && l->open && !uv_is_closing(&l->h.handle)) {
        /* A failed uv_accept leaves libuv's listener paused: listen again to re-arm it. */
        rc = uv_listen(&l->h.stream, LISTEN_BACKLOG, on_connection);
        if (rc < 0)
            fprintf(stderr, "meshtuned: listening again: %s\n", uv_strerror(rc));
    }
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
    l->open = 1;
    s->open_handles++;
    if ((rc = uv_tcp_bind(&l->h.tcp, (struct sockaddr *)&ss, 0)) < 0 ||
        (rc = uv_listen(&l->h.stream, LISTEN_BACKLOG, on_connection)) < 0) {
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
    l->open = 1;
    s->open_handles++;
    /* A stale socket file from a killed daemon would make bind fail. */
    unlink(path);
    if ((rc = uv_pipe_bind(&l->h.pipe, path)) < 0 ||
        (rc = uv_listen(&l->h.stream, LISTEN_BACKLOG, on_connection)) < 0) {
        snprintf(err, errlen, "listen unix:%s: %s", path, uv_strerror(rc));
        return rc;
    }
    return 0;
}

static void listener_on_close(uv_handle_t *h)
{
    struct listener *l = h->data;
    l->open = 0;
    l->srv->open_handles--;
    maybe_closed(l->srv);
}

int server_start(struct server **out, uv_loop_t *loop, const struct daemon_config *cfg,
                 const struct server_handlers *h, char *err, size_t errlen)
{
    struct server *s = calloc(1, sizeof(*s));
    size_t i;
    int rc = 0;

    if (!s) {
        snprintf(err, errlen, "out of memory");
        return UV_ENOMEM;
    }
    s->loop = loop;
    s->cfg = cfg;
    s->handlers = *h;
    if ((rc = uv_timer_init(loop, &s->linger_timer)) < 0) {
        snprintf(err, errlen, "timer: %s", uv_strerror(rc));
        free(s);
        return rc;
    }
    s->linger_timer.data = s;
    s->linger_timer_open = 1;
    s->listeners = calloc(cfg->nlisten ? cfg->nlisten : 1, sizeof(*s->listeners));
    *out = s;
    if ((rc = uv_idle_init(loop, &s->resume_idle)) < 0) {
        snprintf(err, errlen, "idle handle: %s", uv_strerror(rc));
        return rc; /* the caller closes the server (the timer is open) */
    }
    s->resume_idle.data = s;
    s->resume_idle_open = 1;
    if (!s->listeners) {
        snprintf(err, errlen, "out of memory");
        return UV_ENOMEM; /* the caller closes the server (the timer is open) */
    }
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

size_t server_connections(const struct server *s)
{
    return s->nconns;
}

size_t server_memory(const struct server *s)
{
    return s->mem;
}

void server_stop_listening(struct server *s)
{
    size_t i;
    for (i = 0; i < s->nlisteners; i++)
        if (s->listeners[i].open && !uv_is_closing(&s->listeners[i].h.handle))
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
        char *line;
        next = c->next;
        if (c->closing || c->lingering || c->ended)
            continue;
        line = rpc_error_line(NULL, RPC_SHUTTING_DOWN, "the server is shutting down", NULL, &n);
        conn_send_last(c, line, n);
    }
    maybe_closed(s);
}

void server_free(struct server *s)
{
    free(s->read_buf);
    free(s->listeners);
    free(s);
}
