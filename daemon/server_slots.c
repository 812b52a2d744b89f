/* server_slots.c: who gets a connection slot when limits.max_connections are taken — the
 * peer a connection comes from, and which connection a newcomer may take the slot of. Reading
 * and writing connections is conn.c's business; this file only chooses.
 *
 * The policy (proto/PROTOCOL.md, "Limits"): a full table first gives up the connection idle
 * the longest (no request in flight, nothing unsent, no job.watch subscription, idle for
 * SLOT_IDLE_MS at least), so that idle connections of a broken or hostile client cannot keep
 * the others out. Connections that are busy or watch jobs are not idle; so that one client
 * cannot hold the table with them, a client (a uid on a Unix socket or on loopback, an address
 * otherwise) holding more than half of the slots gives up its connection idle the longest to
 * another client's newcomer. A newcomer that still has to authenticate only takes the slot of
 * an idle connection that has not authenticated either: without the token, no one can push an
 * authenticated client out.
 */
#define _GNU_SOURCE /* struct ucred (SO_PEERCRED) */
#include "server_int.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>

#include "config.h"

/* How long a connection must have been idle before a newcomer may take its slot: long enough
 * that a client between two requests of a conversation keeps its connection. */
#define SLOT_IDLE_MS 5000

/* The local endpoint of a loopback TCP connection's client as the kernel prints it in
 * /proc/net/tcp{,6}: "0100007F:D431" (the address's bytes as 32-bit words, the port). */
static void proc_net_addr(const struct sockaddr *sa, char *out, size_t outlen)
{
    if (sa->sa_family == AF_INET) {
        const struct sockaddr_in *in = (const struct sockaddr_in *)sa;
        snprintf(out, outlen, "%08X:%04X", (unsigned)in->sin_addr.s_addr, ntohs(in->sin_port));
    } else {
        const struct sockaddr_in6 *in6 = (const struct sockaddr_in6 *)sa;
        uint32_t w[4];
        memcpy(w, &in6->sin6_addr, sizeof w);
        snprintf(out, outlen, "%08X%08X%08X%08X:%04X", (unsigned)w[0], (unsigned)w[1],
                 (unsigned)w[2], (unsigned)w[3], ntohs(in6->sin6_port));
    }
}

/* The uid owning the client end (`peer`, its address seen from here; `self` ours) of a
 * loopback connection, from the kernel's socket table; -1 when not found. A socket of the
 * same host is listed there with its owner, whoever reads the table. */
static long loopback_uid(const struct sockaddr *peer, const struct sockaddr *self)
{
    char want_local[48], want_remote[48], line[512];
    const char *table = peer->sa_family == AF_INET ? "/proc/net/tcp" : "/proc/net/tcp6";
    long uid = -1;
    FILE *f;

    proc_net_addr(peer, want_local, sizeof want_local);
    proc_net_addr(self, want_remote, sizeof want_remote);
    if (!(f = fopen(table, "r")))
        return -1;
    while (uid < 0 && fgets(line, sizeof line, f)) {
        char local[48], remote[48];
        unsigned state;
        long u;
        /* "  sl  local_address rem_address   st tx_queue:rx_queue tr:tm->when retrnsmt uid" */
        if (sscanf(line, " %*u: %47s %47s %x %*s %*s %*s %ld", local, remote, &state, &u) == 4 &&
            !strcmp(local, want_local) && !strcmp(remote, want_remote))
            uid = u;
    }
    fclose(f);
    return uid;
}

/* An IPv4 client of an IPv6 socket is named as IPv4, as its own socket is (/proc/net/tcp). */
static void unmap_v4(struct sockaddr_storage *ss)
{
    struct sockaddr_in6 *in6 = (struct sockaddr_in6 *)ss;
    struct sockaddr_in in;
    if (ss->ss_family != AF_INET6 || !IN6_IS_ADDR_V4MAPPED(&in6->sin6_addr))
        return;
    memset(&in, 0, sizeof in);
    in.sin_family = AF_INET;
    in.sin_port = in6->sin6_port;
    memcpy(&in.sin_addr, in6->sin6_addr.s6_addr + 12, 4);
    memcpy(ss, &in, sizeof in);
}

static int is_loopback(const struct sockaddr *sa)
{
    if (sa->sa_family == AF_INET)
        return (ntohl(((const struct sockaddr_in *)sa)->sin_addr.s_addr) >> 24) == 127;
    return IN6_IS_ADDR_LOOPBACK(&((const struct sockaddr_in6 *)sa)->sin6_addr);
}

void slots_identify(struct conn *c, int is_tcp)
{
    struct sockaddr_storage peer, self;
    int plen = sizeof peer, slen = sizeof self;
    char host[INET6_ADDRSTRLEN];
    long uid;

    snprintf(c->peer, sizeof c->peer, "an unknown client");
    if (!is_tcp) {
        /* A Unix socket's client is its user: the kernel says which. */
        uv_os_fd_t fd;
        struct ucred cred;
        socklen_t len = sizeof cred;
        if (uv_fileno(&c->h.handle, &fd) == 0 &&
            getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cred, &len) == 0)
            snprintf(c->peer, sizeof c->peer, "uid %ld", (long)cred.uid);
        return;
    }
    if (uv_tcp_getpeername(&c->h.tcp, (struct sockaddr *)&peer, &plen) < 0 ||
        uv_tcp_getsockname(&c->h.tcp, (struct sockaddr *)&self, &slen) < 0)
        return;
    unmap_v4(&peer);
    unmap_v4(&self);
    /* On loopback every local client has the same address: its user tells them apart. */
    if (is_loopback((struct sockaddr *)&peer) &&
        (uid = loopback_uid((struct sockaddr *)&peer, (struct sockaddr *)&self)) >= 0) {
        snprintf(c->peer, sizeof c->peer, "uid %ld", uid);
        return;
    }
    if (uv_ip_name((struct sockaddr *)&peer, host, sizeof host) == 0)
        snprintf(c->peer, sizeof c->peer, "%s", host);
}

/* A connection that holds its slot for nothing now: no request in flight or partly read,
 * nothing to write, no job it watches. */
static int conn_is_idle(const struct conn *c)
{
    return !c->held && !c->pending && !c->deferred && !c->output_paused && !c->unsent &&
           !c->writing && !c->queue && !c->watching && c->framer.line.len == 0;
}

static int conn_is_live(const struct conn *c)
{
    return !c->closing && !c->lingering && !c->ended;
}

size_t slots_taken(const struct server *s, const struct conn *except)
{
    size_t n = 0;
    for (const struct conn *c = s->conns; c; c = c->next)
        n += c != except && conn_is_live(c);
    return n;
}

static size_t peer_count(const struct server *s, const struct conn *nc, const char *peer)
{
    size_t n = 0;
    for (const struct conn *c = s->conns; c; c = c->next)
        n += c != nc && conn_is_live(c) && !strcmp(c->peer, peer);
    return n;
}

struct conn *slots_victim(struct server *s, struct conn *nc, char *why, size_t whylen)
{
    const size_t max = s->cfg->limits.max_connections;
    uint64_t now = uv_now(s->loop);
    struct conn *c, *best = NULL, *hog = NULL;
    size_t hog_n = 0;
    int nc_unauthed = nc->needs_auth && !nc->authed;

    /* The connection idle the longest, SLOT_IDLE_MS at least. */
    for (c = s->conns; c; c = c->next) {
        if (c == nc || !conn_is_live(c) || !conn_is_idle(c) || now - c->active_at < SLOT_IDLE_MS)
            continue;
        if (nc_unauthed && !(c->needs_auth && !c->authed))
            continue;
        if (!best || c->active_at < best->active_at)
            best = c;
    }
    if (best) {
        snprintf(why, whylen, "this connection was idle for %llu s and gives its slot to a new "
                 "one: the daemon is at its limit of %zu connections (limits.max_connections)",
                 (unsigned long long)((now - best->active_at) / 1000), max);
        return best;
    }
    if (nc_unauthed)
        return NULL;
    /* No one is idle: the client holding the most slots, past half of them, gives one up. */
    for (c = s->conns; c; c = c->next) {
        size_t n;
        if (c == nc || !conn_is_live(c) || !strcmp(c->peer, nc->peer) ||
            (hog && !strcmp(c->peer, hog->peer)))
            continue;
        if ((n = peer_count(s, nc, c->peer)) > hog_n) {
            hog = c;
            hog_n = n;
        }
    }
    if (!hog || hog_n <= max / 2)
        return NULL;
    /* Its connection idle the longest, one with nothing in flight first. */
    for (c = s->conns; c; c = c->next) {
        if (c == nc || !conn_is_live(c) || strcmp(c->peer, hog->peer))
            continue;
        if (!best || (conn_is_idle(c) && !conn_is_idle(best)) ||
            (conn_is_idle(c) == conn_is_idle(best) && c->active_at < best->active_at))
            best = c;
    }
    snprintf(why, whylen, "this connection gives its slot to another client's new one: the "
             "daemon is at its limit of %zu connections (limits.max_connections) and this "
             "connection's client (%s) holds %zu of them, more than half", max, best->peer, hog_n);
    return best;
}
