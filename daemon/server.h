/* server.h: the daemon's listeners (server.c) and client connections (conn.c) — TCP and Unix
 * sockets, line framing, authentication state, ordered output, per-connection limits and one
 * memory budget over all connections.
 *
 * What a request means is not the server's business: it frames lines, decodes them
 * (proto/rpc.h), hands each to the dispatch callback it was given and writes what comes back.
 * Dependencies point one way: the methods (methods.h) use the conn_* calls below to answer on
 * a connection; server.c and conn.c never include methods.h. main.c wires the two together.
 */
#ifndef DAEMON_SERVER_H
#define DAEMON_SERVER_H

#include <stddef.h>
#include <stdint.h>

#include <jansson.h>
#include <uv.h>

#include "../proto/rpc.h"

struct daemon_config;

struct server;
struct conn;
struct conn_line;

/* Answers one decoded request of connection `c` (req borrowed for the call): sends its answer
 * with conn_send_answer when the request has an id (a notification gets none), or reserves its
 * place with conn_reserve to send it later, then any notification lines it causes with
 * conn_send. The connection reads everything in the order it was queued, so answers come in
 * the order of the requests. Returns 0, or -1 when out of memory before anything was sent: the server then
 * answers -32603 itself, or ends the connection when not even that line can be built (its
 * client would otherwise wait for an answer that never comes). */
typedef int server_dispatch_cb(void *data, struct conn *c, const struct rpc_request *req);
/* Called once when a connection goes away, before its memory is freed: its owner of
 * conn_user() data drops its references now. */
typedef void server_conn_closed_cb(void *data, struct conn *c);

struct server_handlers {
    server_dispatch_cb *dispatch;
    server_conn_closed_cb *conn_closed; /* may be NULL */
    void *data;                         /* borrowed; handed to both */
};

/* Starts listening on every address of the config ("HOST:PORT" or "unix:PATH"). A listener on
 * a non-loopback address requires the config's token; its connections must `auth` first.
 * `cfg` is borrowed for the server's lifetime, `h` is copied. Returns 0, or a negative uv code
 * with a message naming the address; after a failure *out may be set and must still be closed
 * (server_close) and freed. */
int server_start(struct server **out, uv_loop_t *loop, const struct daemon_config *cfg,
                 const struct server_handlers *h, char *err, size_t errlen);

/* The TCP port the first TCP listener is bound to (useful with port 0), or 0. */
int server_port(const struct server *s);

/* Stops accepting; open connections stay until server_close. */
void server_stop_listening(struct server *s);
/* Closes every listener and connection: each open connection first gets one -32006 "shutting
 * down" error line (id null), delivered before it closes (at most 2 s later). `cb` runs when
 * every handle is closed, after which server_free releases the memory. */
void server_close(struct server *s, void (*cb)(void *data), void *data);
void server_free(struct server *s);
size_t server_connections(const struct server *s);
/* Bytes the connections hold now (framer buffers, queued output), as limits.max_memory counts
 * them. */
size_t server_memory(const struct server *s);

/* ---- what the methods may do with a connection (conn.c) ---- */

/* Queues one complete line that is not an answer, e.g. a job.watch event (stolen: a malloc'd
 * buffer from the rpc_*_line builders; NULL is ignored). Lines are written in the order they
 * were queued. A connection whose unread output would pass limits.max_output is closed (its
 * requests are paused past half of it, but events keep coming); one that would take the
 * daemon past limits.max_memory gets one -32002 line and is closed. */
void conn_send(struct conn *c, char *line, size_t len);
/* As conn_send for the answer to request `id` (borrowed), except that unread output never
 * closes the connection: past half of limits.max_output the connection stops reading requests
 * until its client has read its answers, which bounds them. An answer larger than
 * limits.max_output can never be delivered, so the client gets a -32002 error answer to the
 * same id (data.limit "max_output", data.max, data.size) instead. */
void conn_send_answer(struct conn *c, const json_t *id, char *line, size_t len);
/* A place in the connection's output for an answer that is sent later (worked out off the
 * loop): what is queued after it waits for it, so the client still reads its answers in the
 * order of its requests; and the connection's later requests wait for it too (reading stops
 * until it is sent), so they also run in order: a job.watch sent right after a job.submit
 * whose answer waits for a worker sees the job. NULL when out of memory. Fill it exactly once
 * with
 * conn_reserved_send, also when the connection has ended in between (the call then only
 * releases the place). A connection that ends on its own account (shutdown, a limit) does not
 * wait for reserved answers: their places are dropped from its output. */
struct conn_line *conn_reserve(struct conn *c);
/* As conn_send_answer into the place `l` (freed by this call). */
void conn_reserved_send(struct conn_line *l, const json_t *id, char *line, size_t len);
int conn_authenticated(const struct conn *c);
int conn_needs_auth(const struct conn *c);
void conn_set_authenticated(struct conn *c);
/* Closes the connection after what is queued has been written. */
void conn_close_after_write(struct conn *c);
/* Whether the connection has job.watch subscriptions: a watching connection waits for events,
 * it is not idle, and a newcomer does not take its slot for being idle (server_slots.c). */
void conn_set_watching(struct conn *c, int watching);
/* Per-connection storage for the dispatch callback's owner (e.g. its watches); released by it
 * in its conn_closed callback. */
void **conn_user(struct conn *c);

#endif
