/* rpc_client.h: the client end of proto/PROTOCOL.md over a blocking socket — connect to TCP
 * HOST:PORT or unix:PATH, authenticate with a token file, send a request and wait for its
 * response, and read the notifications that follow a job.watch. One request at a time.
 */
#ifndef CLIENT_RPC_CLIENT_H
#define CLIENT_RPC_CLIENT_H

#include <stddef.h>

#include <jansson.h>

#include "../proto/rpc.h"

#define RPC_CLIENT_DEFAULT_CONNECT "127.0.0.1:7878"
/* Responses can carry a whole mesh (job.result with "mesh": "msh"). */
#define RPC_CLIENT_MAX_LINE (256u << 20)

struct rpc_client {
    int fd;
    struct rpc_framer framer;
    char buf[65536];      /* bytes read but not yet framed */
    size_t pos, len;
    json_int_t next_id;
    json_t *pending;      /* owned: notifications read while waiting for a response */
};

enum {
    RPC_CLIENT_EDAEMON = -1, /* the daemon answered an error (in *e) */
    RPC_CLIENT_EIO = -2      /* connect/read/write failed or the daemon closed (message in e) */
};

/* Connects to `target` ("HOST:PORT", "[V6]:PORT" or "unix:PATH"; NULL: $MESHTUNE_CONNECT,
 * else the default) and, when `token_file` (NULL: $MESHTUNE_TOKEN_FILE) is set, sends auth
 * with the file's first line. Returns 0, RPC_CLIENT_EIO (unreachable; message in e), or
 * RPC_CLIENT_EDAEMON (auth refused). A token file that cannot be read is RPC_CLIENT_EIO
 * with e->code 0 (a local problem, not the daemon's). */
int rpc_client_connect(struct rpc_client *c, const char *target, const char *token_file,
                       struct rpc_error *e);
void rpc_client_close(struct rpc_client *c);

/* Sends method(params) (params stolen, NULL = {}) and waits for its response; notifications
 * that arrive first are kept for rpc_client_next. Returns 0 with *result a new reference,
 * RPC_CLIENT_EDAEMON with the daemon's error in *e, or RPC_CLIENT_EIO. */
int rpc_client_call(struct rpc_client *c, const char *method, json_t *params, json_t **result,
                    struct rpc_error *e);

/* The next notification (kept or newly read): *method borrowed from *msg, *params borrowed,
 * *msg a new reference to the whole message. Returns 0 or RPC_CLIENT_EIO. */
int rpc_client_next(struct rpc_client *c, json_t **msg, const char **method, json_t **params,
                    struct rpc_error *e);

#endif
