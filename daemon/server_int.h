/* server_int.h: what server.c (listeners, accept, shutdown) and conn.c (one connection) share.
 * Private to those two files; the public face is server.h. */
#ifndef DAEMON_SERVER_INT_H
#define DAEMON_SERVER_INT_H

#include "server.h"

#include "../proto/rpc.h"

/* How long a connection the server ends on its own account lingers (conn.c, at the top). */
#define LINGER_MS 2000
/* A read's requests run for at most this long, or this many of them, before the connection
 * yields the loop: the rest waits in its `pending` for the loop's next turn, after the other
 * connections' reads, so that a client pipelining costly requests cannot starve the others. */
#define CONN_FEED_NS 2000000
#define CONN_FEED_LINES 256
/* A connection whose unsent output reaches CONN_OUTPUT_HIGH(max_output) stops reading its
 * requests (a slow reader is slowed down, not closed) until its client has read it down to
 * CONN_OUTPUT_LOW(max_output): its own socket buffers what it sends meanwhile. The answer that
 * crosses the mark is still queued, so its unsent output stays under half of max_output plus
 * one answer (at most max_output, answer_fit). */
#define CONN_OUTPUT_HIGH(max_output) ((max_output) / 2)
#define CONN_OUTPUT_LOW(max_output) ((max_output) / 4)
/* Lines handed to one uv_write: what queued up while the previous write was in flight. */
#define CONN_WRITE_BATCH 64

union stream_handle {
    uv_tcp_t tcp;
    uv_pipe_t pipe;
    uv_handle_t handle;
    uv_stream_t stream;
};

struct listener {
    union stream_handle h;
    struct server *srv;
    int needs_auth;
    int is_tcp;
    int open;          /* h initialised and not yet closed */
    /* Where a connection the server cannot take (no memory for it) is accepted only to be
     * closed: libuv stops accepting until uv_accept is called, so a listener that returned
     * from its callback without accepting would go deaf for good. */
    union stream_handle refuse;
    int refuse_busy;   /* `refuse` holds a connection being closed */
    int refuse_waiting; /* another connection waits for `refuse` to be free */
};

/* One queued output line (taken from conn_send), or the place of an answer still to come
 * (conn_reserve: `reserved`, buf NULL). A reserved place whose connection ends is detached
 * (conn NULL, out of the queue) and freed by conn_reserved_send. */
struct conn_line {
    struct conn_line *next;
    char *buf;
    size_t len;
    struct conn *conn;
    int reserved;
    int holds;             /* its connection's later requests wait for it (conn_reserve) */
};

struct conn {
    union stream_handle h;
    struct server *srv;
    struct rpc_framer framer;
    int needs_auth, authed;
    int closing;           /* uv_close called */
    int close_after_write;
    int ended;             /* its last line is queued (conn_send_last): nothing may follow */
    int lingering;         /* shut down after its last line; reads are discarded */
    uint64_t linger_until; /* uv_now deadline of a lingering connection */
    uint64_t auth_until;   /* uv_now deadline to authenticate by (needs_auth), 0: none */
    uv_shutdown_t shutdown_req;
    /* Output, in order: `queue` waits for the write in flight (`inflight`, `ninflight` lines
     * handed to write_req) to finish. */
    struct conn_line *queue, **queue_tail;
    struct conn_line *inflight[CONN_WRITE_BATCH];
    size_t ninflight;
    uv_write_t write_req;
    int writing;
    size_t unsent;         /* bytes queued or in flight */
    size_t mem;            /* what this connection counts against limits.max_memory */
    void *user;
    /* Reserved answers its later requests wait for, and the input read meanwhile (reading
     * stops while held: the peer's own socket buffers what it sends next). */
    int held, read_stopped, feeding;
    int deferred;          /* yielded the loop (CONN_FEED_NS): `pending` resumes next turn */
    int output_paused;     /* stopped reading over CONN_OUTPUT_HIGH until its output drains */
    /* For the choice of whose slot a newcomer takes (server_slots.c). */
    uint64_t active_at;    /* uv_now of its last request, or of its accept */
    int watching;          /* it has job.watch subscriptions (conn_set_watching) */
    char peer[64];         /* its client: "uid 1000", "192.0.2.7" (slots_identify) */
    char *pending;
    size_t npending;
    struct conn *prev, *next;
};

struct server {
    uv_loop_t *loop;
    const struct daemon_config *cfg;
    struct server_handlers handlers;
    struct listener *listeners;
    size_t nlisteners;
    size_t open_handles;   /* listeners and refuse handles not yet closed */
    struct conn *conns;
    size_t nconns;
    size_t mem;            /* sum of every connection's mem */
    int port;
    int closing;
    uv_timer_t linger_timer; /* closes lingering connections past their deadline, and
                              * refuses those that did not authenticate in time */
    uint64_t timer_due;      /* uv_now when linger_timer fires, while it is active */
    int linger_timer_open;
    uv_idle_t resume_idle;   /* runs the input of deferred connections (conn.c) */
    int resume_idle_open;
    void (*closed_cb)(void *data);
    void *closed_data;
    /* The one read buffer (conn.c's on_alloc): a read is handled before the next begins and
     * what a connection keeps of it is copied, so every connection reads into this. */
    char *read_buf;
    int read_buf_busy;
};

/* conn.c, for server.c */

/* Accepts the pending connection of `server_stream` as a new connection of the listener's
 * server, reading (or told why not, e.g. over max_connections) and returns 0. UV_ENOMEM: no
 * memory for it, nothing accepted (the caller accepts it elsewhere to close it). Another
 * negative code: uv_accept failed, after which libuv's listener is paused (the caller re-arms
 * it). */
int conn_accept(struct listener *l, uv_stream_t *server_stream);
/* Queues `line` (stolen) past every limit as the connection's last one and ends it after
 * (conn_linger). */
void conn_send_last(struct conn *c, char *line, size_t len);

/* server_slots.c, for conn.c */

/* Names the client of accepted connection `c` in c->peer: its uid on a Unix socket or on
 * loopback TCP, its address otherwise. */
void slots_identify(struct conn *c, int is_tcp);
/* Live connections (not ending) but `except`. */
size_t slots_taken(const struct server *s, const struct conn *except);
/* The connection that gives its slot to newcomer `nc` when max_connections are taken (the
 * policy is at the top of server_slots.c), with the reason it is told in why; NULL: none,
 * the newcomer is refused. */
struct conn *slots_victim(struct server *s, struct conn *nc, char *why, size_t whylen);

/* server.c, for conn.c: a connection's close callback ran. */
void server_conn_gone(struct server *s, struct conn *c);

#endif
