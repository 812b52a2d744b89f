/* methods.h: the JSON-RPC methods of proto/PROTOCOL.md on top of the scheduler and the store.
 * The server (server.h) hands them decoded requests through the handlers below; they answer
 * on the connection (conn_send_answer) and send later lines (job.watch events) with
 * conn_send. This module uses
 * server.h; the server never includes this header. */
#ifndef DAEMON_METHODS_H
#define DAEMON_METHODS_H

#include <stddef.h>
#include <stdint.h>

#include <uv.h>

#include "server.h"

struct daemon_config;
struct sched;
struct store;
struct pool;
struct methods_cache;

struct methods {
    const struct daemon_config *cfg;
    struct sched *sched; /* NULL once the scheduler has closed */
    struct store *store;
    struct pool *pool;
    const struct adapters_config *adapters; /* the registry: entries with an error are listed */
    uv_loop_t *loop;
    uint64_t started_ms;
    int shutting_down;
    struct methods_cache *cache; /* owned: job.get's serialized summaries (methods_free) */
    struct inspect_call *loading; /* geometries a worker is loading (methods_geometry.c) */
    struct methods_loaded *loaded; /* owned: geometries loaded before (methods_geometry.c) */
};

/* Fills *h with the dispatch callback and the connection-closed hook (which drops a closed
 * connection's watches), `m` (borrowed, must outlive the server) as their data. */
void methods_handlers(struct methods *m, struct server_handlers *h);

/* Releases what the methods keep between requests (the fields above are borrowed). */
void methods_free(struct methods *m);

/* server_dispatch_cb (server.h) over a struct methods: runs one request and answers it. */
int methods_dispatch(void *m, struct conn *c, const struct rpc_request *req);

#endif
