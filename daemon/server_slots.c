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
#include <unistd.h>

#include <linux/inet_diag.h>
#include <linux/netlink.h>
#include <linux/sock_diag.h>
#include <netinet/in.h>

#include "config.h"

/* How long a connection must have been idle before a newcomer may take its slot: long enough
 * that a client between two requests of a conversation keeps its connection. */
#define SLOT_IDLE_MS 5000

/* An endpoint's address and port as sock_diag names them (network byte order). */
static void diag_endpoint(const struct sockaddr *sa, __be16 *port, __be32 addr[4])
{
    if (sa->sa_family == AF_INET) {
        const struct sockaddr_in *in = (const struct sockaddr_in *)sa;
        *port = in->sin_port;
        memcpy(addr, &in->sin_addr, 4);
    } else {
        const struct sockaddr_in6 *in6 = (const struct sockaddr_in6 *)sa;
        *port = in6->sin6_port;
        memcpy(addr, &in6->sin6_addr, 16);
    }
}

/* The uid owning the client end of a loopback connection (`peer`, its address seen from here;
 * `self` ours), asked of the kernel's socket table (sock_diag) by its exact addresses: one
 * hash lookup, however many sockets the host has. -1 when it does not say. */
static long loopback_uid(const struct sockaddr *peer, const struct sockaddr *self)
{
    struct {
        struct nlmsghdr h;
        struct inet_diag_req_v2 r;
    } req;
    union {
        struct nlmsghdr h;
        char buf[1024];
    } ans;
    struct sockaddr_nl kernel = {.nl_family = AF_NETLINK};
    long uid = -1;
    ssize_t n;
    int fd;

    memset(&req, 0, sizeof req);
    req.h.nlmsg_len = sizeof req;
    req.h.nlmsg_type = SOCK_DIAG_BY_FAMILY;
    req.h.nlmsg_flags = NLM_F_REQUEST; /* not a dump: the one socket */
    req.r.sdiag_family = (uint8_t)peer->sa_family;
    req.r.sdiag_protocol = IPPROTO_TCP;
    req.r.idiag_states = ~0u;
    /* The client's socket: its source is our peer, its destination us. */
    diag_endpoint(peer, &req.r.id.idiag_sport, req.r.id.idiag_src);
    diag_endpoint(self, &req.r.id.idiag_dport, req.r.id.idiag_dst);
    req.r.id.idiag_cookie[0] = req.r.id.idiag_cookie[1] = INET_DIAG_NOCOOKIE;
    if ((fd = socket(AF_NETLINK, SOCK_DGRAM | SOCK_CLOEXEC, NETLINK_SOCK_DIAG)) < 0)
        return -1;
    if (sendto(fd, &req, sizeof req, 0, (struct sockaddr *)&kernel, sizeof kernel) ==
            (ssize_t)sizeof req &&
        (n = recv(fd, &ans, sizeof ans, 0)) >= (ssize_t)NLMSG_LENGTH(sizeof(struct inet_diag_msg)) &&
        ans.h.nlmsg_type == SOCK_DIAG_BY_FAMILY)
        uid = (long)((struct inet_diag_msg *)NLMSG_DATA(&ans.h))->idiag_uid;
    close(fd);
    return uid;
}

/* An IPv4 client of an IPv6 socket is named as IPv4: its own socket is an IPv4 one. */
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
           !c->writing && !c->queue && !c->watching &&
           (c->framer.line.len == 0 || c->framer.returned); /* returned: a line handled */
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
    struct conn *c, *best = NULL;
    const char *hog = NULL; /* borrowed from one of its connections */
    size_t votes = 0, hog_n;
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
    /* No one is idle: a client holding more than half of the slots gives one up. Such a client
     * is the majority of the live connections (max_connections of them when this is called),
     * which one pass finds (a majority vote) and a second counts: linear in the connections,
     * however many limits.max_connections allows. */
    for (c = s->conns; c; c = c->next) {
        if (c == nc || !conn_is_live(c))
            continue;
        if (!votes) {
            hog = c->peer;
            votes = 1;
        } else if (!strcmp(c->peer, hog)) {
            votes++;
        } else {
            votes--;
        }
    }
    if (!hog || !strcmp(hog, nc->peer) || (hog_n = peer_count(s, nc, hog)) <= max / 2)
        return NULL;
    /* Its connection idle the longest, one with nothing in flight first. */
    for (c = s->conns; c; c = c->next) {
        if (c == nc || !conn_is_live(c) || strcmp(c->peer, hog))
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
