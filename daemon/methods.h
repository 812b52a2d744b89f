/* methods.h: the JSON-RPC methods of proto/PROTOCOL.md on top of the scheduler and the store.
 * The server hands it decoded requests; it answers with complete lines. */
#ifndef DAEMON_METHODS_H
#define DAEMON_METHODS_H

#include <stddef.h>

#include <jansson.h>
#include <uv.h>

#include "../proto/rpc.h"

struct conn;
struct daemon_config;
struct sched;
struct store;
struct pool;
struct server;

struct methods {
    const struct daemon_config *cfg;
    struct sched *sched;
    struct store *store;
    struct pool *pool;
    uv_loop_t *loop;
    uint64_t started_ms;
    int shutting_down;
};

/* Registers the connection-close hook on `srv` (drops a closed connection's watches). */
void methods_attach(struct methods *m, struct server *srv);

/* Runs one request and returns its response line (new malloc'd buffer, length in *len), or
 * NULL if nothing is to be sent. Notifications the request starts (job.watch) are sent later
 * through conn_send. */
char *methods_dispatch(struct methods *m, struct conn *c, const struct rpc_request *req,
                       size_t *len);

#endif
