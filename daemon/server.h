/* server.h: the daemon's listeners and client connections — TCP and Unix sockets, line framing,
 * authentication, ordered responses and notification streams, per-connection limits.
 *
 * What a request means is methods.c's business; the server only frames lines, decodes them
 * (proto/rpc.h), hands them to methods_dispatch() and writes what comes back.
 */
#ifndef DAEMON_SERVER_H
#define DAEMON_SERVER_H

#include <stddef.h>
#include <stdint.h>

#include <jansson.h>
#include <uv.h>

struct daemon_config;
struct methods;

struct server;
struct conn;

/* Starts listening on every address of the config ("HOST:PORT" or "unix:PATH"). A listener on
 * a non-loopback address requires the config's token; its connections must `auth` first.
 * Returns 0, or a negative uv code with a message naming the address. */
int server_start(struct server **out, uv_loop_t *loop, const struct daemon_config *cfg,
                 struct methods *m, char *err, size_t errlen);

/* The TCP port the first TCP listener is bound to (useful with port 0), or 0. */
int server_port(const struct server *s);

/* Stops accepting; open connections stay until server_close. */
void server_stop_listening(struct server *s);
/* Closes every listener and connection: each open connection first gets one -32006 "shutting
 * down" error line (id null), delivered before it closes (at most 2 s later). `cb` runs when
 * every handle is closed, after which server_free releases the memory. */
void server_close(struct server *s, void (*cb)(void *data), void *data);
void server_free(struct server *s);

/* ---- what methods.c may do with a connection ---- */

/* Queues one complete line (stolen: a malloc'd buffer from the rpc_*_line builders). A
 * connection whose unread output passes the limit is closed. */
void conn_send(struct conn *c, char *line, size_t len);
int conn_authenticated(const struct conn *c);
int conn_needs_auth(const struct conn *c);
void conn_set_authenticated(struct conn *c);
/* Closes the connection after what is queued has been written. */
void conn_close_after_write(struct conn *c);
/* Per-connection storage for methods.c (e.g. its watches); freed through the hook below. */
void **conn_user(struct conn *c);
/* Called once when a connection goes away, before its memory is freed. */
void server_set_conn_closed_hook(struct server *s, void (*hook)(struct conn *c, void *data),
                                 void *data);
size_t server_connections(const struct server *s);

#endif
