/* daemon_load.c: bench_daemon's load generator (daemon_load.h): LOAD_CONNS connections on one
 * libuv loop asking the daemon one method, in a closed loop or an open one.
 *
 * Closed loop (rate 0): each connection sends its next request the moment the answer to its
 * last one arrives. That finds the most the daemon answers per second, and only that: with
 * one request outstanding on each connection there are always LOAD_CONNS requests in the
 * system, so by Little's law the mean latency is LOAD_CONNS / rate whatever the daemon does
 * (100 connections at 38 k/s: 2.6 ms), and its p99 is the depth of the queue at saturation.
 *
 * Open loop (rate > 0, as wrk2 does): request k is due at t0 + k / rate, on connection
 * k % LOAD_CONNS, and goes out when it is due (a timerfd wakes the loop at the next due time,
 * at most every TICK_NS; a libuv timer has only milliseconds). Its latency counts from when it
 * was due, not from when it went out: a request due while its connection still waits for the
 * previous answer goes out when that answer arrives, and its latency includes the wait.
 * Otherwise a daemon that stalls for 50 ms would delay the requests that should have gone out
 * meanwhile and be timed only on the one it stalled on ("coordinated omission"). The run ends
 * when every scheduled request is answered; the rate the sends achieved and their lateness
 * against the schedule are measured too, to show the generator held it. */
#define _XOPEN_SOURCE 700
#include "daemon_load.h"

#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <sys/timerfd.h>
#include <time.h>
#include <unistd.h>

#include <uv.h>

#define TICK_NS 200000 /* the open loop's send granularity (see open_tick) */

double load_cpu_seconds(pid_t pid)
{
    char path[64], buf[1024], *p;
    unsigned long long ut = 0, stime = 0;
    FILE *f;
    size_t n;
    snprintf(path, sizeof path, "/proc/%d/stat", (int)pid);
    f = fopen(path, "r");
    if (!f)
        return 0;
    n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = 0;
    p = strrchr(buf, ')'); /* the command name may hold spaces */
    if (!p || sscanf(p + 2, "%*c %*d %*d %*d %*d %*d %*u %*u %*u %*u %*u %llu %llu", &ut,
                     &stime) != 2)
        return 0;
    return (double)(ut + stime) / (double)sysconf(_SC_CLK_TCK);
}

/* Time the process's main thread (the daemon's event loop) spent runnable but waiting for a
 * CPU so far, from /proc/PID/schedstat (its second field, in ns); 0 if unreadable. */
static double wait_seconds(pid_t pid)
{
    char path[64];
    unsigned long long run = 0, wait = 0;
    FILE *f;
    snprintf(path, sizeof path, "/proc/%d/schedstat", (int)pid);
    f = fopen(path, "r");
    if (!f)
        return 0;
    if (fscanf(f, "%llu %llu", &run, &wait) != 2)
        wait = 0;
    fclose(f);
    return (double)wait / 1e9;
}

struct load;

struct load_conn {
    uv_tcp_t tcp;
    uv_connect_t connect;
    uv_write_t write;
    struct load *ld;
    char req[128];
    size_t reqlen;
    uint64_t sent_at;   /* uv_hrtime of the outstanding request; 0 when none */
    uint64_t next_k;    /* open loop: the index of its next (or outstanding) request */
    char head[48];      /* the first bytes of the response being read */
    size_t headlen;
};

struct load {
    uv_loop_t *loop;
    pid_t daemon;       /* whose CPU and waits are measured */
    uv_timer_t timer;   /* closed loop: warm-up, then the window; open loop: a watchdog */
    struct load_conn conns[LOAD_CONNS];
    int connected, closed;
    int running, stopping;
    uint64_t start, stop;
    double daemon_cpu0, daemon_cpu1, bench_cpu0, bench_cpu1, daemon_wait0, daemon_wait1;
    uint64_t *lat_ns;   /* completed requests' latencies */
    size_t nlat, caplat;
    size_t errors;      /* responses that were not a result */
    size_t bytes;
    double seconds;     /* the measured window */
    /* open loop */
    double rate;
    uint64_t t0;        /* request k is due at t0 + k * 1e9 / rate ns */
    uint64_t nwarm, ntotal, due_k; /* due_k: the first request not yet due */
    uint64_t answered;
    int tfd;
    uv_poll_t tick;
    uint64_t *late_ns;  /* per measured request: send time - due time */
    unsigned char *held; /* per measured request: due while its connection waited */
    uint64_t first_send, last_send;
};

static void load_send(struct load_conn *lc);
static void open_send(struct load_conn *lc, int held);
static void open_finish(struct load *ld, uint64_t now);

static uint64_t due_ns(const struct load *ld, uint64_t k)
{
    return ld->t0 + (uint64_t)((double)k * 1e9 / ld->rate);
}

static void load_on_close(uv_handle_t *h)
{
    struct load_conn *lc = h->data;
    lc->ld->closed++;
}

static void load_on_alloc(uv_handle_t *h, size_t suggested, uv_buf_t *buf)
{
    static char slab[1 << 17]; /* one loop, reads are consumed before the next alloc */
    (void)h;
    (void)suggested;
    buf->base = slab;
    buf->len = sizeof slab;
}

static void lat_push(struct load *ld, uint64_t ns)
{
    if (ld->nlat == ld->caplat) {
        ld->caplat = ld->caplat ? ld->caplat * 2 : 1 << 16;
        ld->lat_ns = realloc(ld->lat_ns, ld->caplat * sizeof(*ld->lat_ns));
        if (!ld->lat_ns)
            bench_die("out of memory");
    }
    ld->lat_ns[ld->nlat++] = ns;
}

/* Open loop: the answer to lc's request next_k arrived at `now`. */
static void open_answered(struct load_conn *lc, uint64_t now, int error)
{
    struct load *ld = lc->ld;
    uint64_t k = lc->next_k;
    if (k >= ld->nwarm) {
        ld->errors += error != 0;
        ld->lat_ns[k - ld->nwarm] = now - due_ns(ld, k);
        ld->nlat++;
    }
    lc->next_k += LOAD_CONNS;
    if (++ld->answered == ld->ntotal) {
        open_finish(ld, now);
        return;
    }
    /* Due while this connection waited: it goes now, its wait counted in its latency. */
    if (lc->next_k < ld->ntotal && due_ns(ld, lc->next_k) <= now)
        open_send(lc, 1);
}

static void load_on_read(uv_stream_t *s, ssize_t nread, const uv_buf_t *buf)
{
    struct load_conn *lc = s->data;
    struct load *ld = lc->ld;
    char *nl;
    int error;
    uint64_t t;
    if (nread < 0) {
        bench_die("job.get connection closed by the daemon: %s", uv_strerror((int)nread));
    }
    if (nread == 0)
        return;
    ld->bytes += (size_t)nread;
    if (lc->headlen < sizeof lc->head - 1) {
        size_t take = sizeof lc->head - 1 - lc->headlen;
        if (take > (size_t)nread)
            take = (size_t)nread;
        memcpy(lc->head + lc->headlen, buf->base, take);
        lc->headlen += take;
        lc->head[lc->headlen] = 0;
    }
    /* One request outstanding: the response's newline is the last byte the daemon sends. */
    nl = memchr(buf->base, '\n', (size_t)nread);
    if (!nl)
        return;
    if (nl != buf->base + nread - 1)
        bench_die("job.get: bytes after the response line (a notification on a plain connection?)");
    t = uv_hrtime();
    error = !strstr(lc->head, "\"result\"");
    lc->headlen = 0;
    if (ld->rate > 0) {
        lc->sent_at = 0;
        open_answered(lc, t, error);
        return;
    }
    if (ld->running && lc->sent_at >= ld->start) {
        ld->errors += error;
        lat_push(ld, t - lc->sent_at);
    }
    lc->sent_at = 0;
    if (ld->stopping) {
        uv_close((uv_handle_t *)&lc->tcp, load_on_close);
        return;
    }
    load_send(lc);
}

static void load_on_write(uv_write_t *w, int status)
{
    if (status < 0)
        bench_die("job.get write: %s", uv_strerror(status));
    (void)w;
}

/* A request goes out in one try_write when the socket takes it (always, for a line this
 * short): a uv_write would add a callback and an epoll_ctl per request to the generator. */
static void load_send(struct load_conn *lc)
{
    uv_buf_t b = uv_buf_init(lc->req, (unsigned)lc->reqlen);
    int n;
    lc->sent_at = uv_hrtime();
    n = uv_try_write((uv_stream_t *)&lc->tcp, &b, 1);
    if (n == (int)lc->reqlen)
        return;
    if (n > 0)
        b = uv_buf_init(lc->req + n, (unsigned)(lc->reqlen - (size_t)n));
    if (uv_write(&lc->write, (uv_stream_t *)&lc->tcp, &b, 1, load_on_write) < 0)
        bench_die("uv_write failed");
}

/* The window's CPU and wait counters start (at the first measured request's due time). */
static void window_begin(struct load *ld, uint64_t at)
{
    ld->running = 1;
    ld->start = at;
    ld->daemon_cpu0 = load_cpu_seconds(ld->daemon);
    ld->daemon_wait0 = wait_seconds(ld->daemon);
    ld->bench_cpu0 = load_cpu_seconds(getpid());
}

static void window_end(struct load *ld, uint64_t at)
{
    ld->stop = at;
    ld->daemon_cpu1 = load_cpu_seconds(ld->daemon);
    ld->daemon_wait1 = wait_seconds(ld->daemon);
    ld->bench_cpu1 = load_cpu_seconds(getpid());
    ld->running = 0;
}

/* Open loop: sends lc's request next_k (due by now); `held`: it was due while the connection
 * waited for its previous answer. */
static void open_send(struct load_conn *lc, int held)
{
    struct load *ld = lc->ld;
    uint64_t k = lc->next_k;
    load_send(lc);
    if (k < ld->nwarm)
        return;
    ld->late_ns[k - ld->nwarm] = lc->sent_at - due_ns(ld, k);
    ld->held[k - ld->nwarm] = (unsigned char)held;
    if (!ld->first_send)
        ld->first_send = lc->sent_at;
    ld->last_send = lc->sent_at;
}

static void tick_arm(struct load *ld, uint64_t at_ns)
{
    struct itimerspec its = {.it_value = {.tv_sec = (time_t)(at_ns / 1000000000u),
                                          .tv_nsec = (long)(at_ns % 1000000000u)}};
    if (!its.it_value.tv_sec && !its.it_value.tv_nsec)
        its.it_value.tv_nsec = 1; /* all zero would disarm it */
    if (timerfd_settime(ld->tfd, TFD_TIMER_ABSTIME, &its, NULL) < 0)
        bench_die("timerfd_settime: %s", strerror(errno));
}

/* Open loop: the requests due by now go out, on the connections that are free; a connection
 * still waiting sends its own when its answer arrives (open_answered). */
static void open_tick(uv_poll_t *p, int status, int events)
{
    struct load *ld = p->data;
    uint64_t expirations, now = uv_hrtime();
    (void)events;
    if (status < 0)
        bench_die("timerfd poll: %s", uv_strerror(status));
    while (ld->due_k < ld->ntotal && due_ns(ld, ld->due_k) <= now) {
        struct load_conn *lc = &ld->conns[ld->due_k % LOAD_CONNS];
        if (ld->due_k == ld->nwarm)
            window_begin(ld, due_ns(ld, ld->nwarm));
        if (!lc->sent_at && lc->next_k == ld->due_k)
            open_send(lc, 0);
        ld->due_k++;
    }
    /* Setting the timer again clears its expirations (the fd is no longer readable): one
     * system call per tick fewer than reading them. Ticks come at most every TICK_NS: the
     * requests due meanwhile go out together at the next (their lateness counted), and the
     * generator does not spend a wake-up per request, of the CPU it shares with the daemon. */
    if (ld->due_k < ld->ntotal) {
        uint64_t next = due_ns(ld, ld->due_k);
        tick_arm(ld, next > now + TICK_NS ? next : now + TICK_NS);
    }
    else if (read(ld->tfd, &expirations, sizeof expirations) < 0 && errno != EAGAIN)
        bench_die("timerfd read: %s", strerror(errno));
}

static void open_finish(struct load *ld, uint64_t now)
{
    window_end(ld, now);
    ld->stopping = 1;
    for (int i = 0; i < LOAD_CONNS; i++)
        uv_close((uv_handle_t *)&ld->conns[i].tcp, load_on_close);
    uv_close((uv_handle_t *)&ld->tick, NULL);
    uv_close((uv_handle_t *)&ld->timer, NULL);
}

static void open_watchdog(uv_timer_t *t)
{
    struct load *ld = t->data;
    bench_die("open loop: %llu of %llu requests answered 30 s past the schedule's end",
        (unsigned long long)ld->answered, (unsigned long long)ld->ntotal);
}

static void load_on_timer(uv_timer_t *t)
{
    struct load *ld = t->data;
    int i;
    if (!ld->running) { /* warm-up over: measure from now */
        window_begin(ld, uv_hrtime());
        uv_timer_start(&ld->timer, load_on_timer, (uint64_t)(ld->seconds * 1000), 0);
        return;
    }
    window_end(ld, uv_hrtime());
    ld->stopping = 1;
    for (i = 0; i < LOAD_CONNS; i++)
        if (!ld->conns[i].sent_at && !uv_is_closing((uv_handle_t *)&ld->conns[i].tcp))
            uv_close((uv_handle_t *)&ld->conns[i].tcp, load_on_close);
    uv_close((uv_handle_t *)&ld->timer, NULL);
}

static void load_on_connect(uv_connect_t *req, int status)
{
    struct load_conn *lc = req->data;
    struct load *ld = lc->ld;
    if (status < 0)
        bench_die("job.get connect: %s", uv_strerror(status));
    uv_tcp_nodelay(&lc->tcp, 1);
    if (uv_read_start((uv_stream_t *)&lc->tcp, load_on_alloc, load_on_read) < 0)
        bench_die("uv_read_start failed");
    if (++ld->connected < LOAD_CONNS)
        return;
    if (ld->rate > 0) {
        /* All connected: the schedule starts 1 ms from now, its first half second warm-up;
         * the watchdog ends a run whose daemon stopped answering. */
        ld->t0 = uv_hrtime() + 1000000;
        tick_arm(ld, ld->t0);
        uv_timer_start(&ld->timer, open_watchdog,
                       (uint64_t)(1000 * ((double)ld->ntotal / ld->rate + 30)), 0);
        return;
    }
    /* All connected: every connection starts its loop; 0.5 s of warm-up first. */
    for (int i = 0; i < LOAD_CONNS; i++)
        load_send(&ld->conns[i]);
    uv_timer_start(&ld->timer, load_on_timer, 500, 0);
}

static int cmp_u64(const void *a, const void *b)
{
    uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return (x > y) - (x < y);
}

/* The q-quantile of n sorted values, in ms (0 when there are none). */
static double quantile_ms(const uint64_t *v, size_t n, double q)
{
    size_t i = (size_t)((double)n * q);
    if (!n)
        return 0;
    return (double)v[i < n ? i : n - 1] / 1e6;
}

/* The lateness figures of an open-loop run (ld->late_ns and held, over ld->nlat requests). */
static void open_lateness(struct load *ld, struct load_result *out)
{
    size_t n = ld->nlat, ngen = 0;
    uint64_t *gen = malloc((n ? n : 1) * sizeof(*gen));
    if (!gen)
        bench_die("out of memory");
    for (size_t i = 0; i < n; i++) {
        out->held += ld->held[i];
        if (!ld->held[i])
            gen[ngen++] = ld->late_ns[i];
    }
    qsort(gen, ngen, sizeof(*gen), cmp_u64);
    out->gen_late_p99_ms = quantile_ms(gen, ngen, 0.99);
    qsort(ld->late_ns, n, sizeof(*ld->late_ns), cmp_u64);
    out->late_p50_ms = quantile_ms(ld->late_ns, n, 0.5);
    out->late_p99_ms = quantile_ms(ld->late_ns, n, 0.99);
    out->late_max_ms = quantile_ms(ld->late_ns, n, 1);
    out->sent_rps = ld->last_send > ld->first_send
                        ? (double)(n - 1) / ((double)(ld->last_send - ld->first_send) / 1e9)
                        : 0;
    free(gen);
}

void load_run(int port, pid_t daemon, const char *method, const json_int_t *jobs,
              size_t njobs, double seconds, double rate, struct load_result *out)
{
    struct load *ld = calloc(1, sizeof(*ld));
    struct sockaddr_in a;
    int i;
    if (!ld)
        bench_die("out of memory");
    memset(out, 0, sizeof(*out));
    ld->daemon = daemon;
    ld->seconds = seconds;
    ld->rate = rate;
    ld->loop = uv_default_loop();
    uv_ip4_addr("127.0.0.1", port, &a);
    uv_timer_init(ld->loop, &ld->timer);
    ld->timer.data = ld;
    if (rate > 0) {
        ld->nwarm = (uint64_t)(rate * 0.5);
        ld->ntotal = ld->nwarm + (uint64_t)(rate * seconds);
        ld->lat_ns = calloc(ld->ntotal - ld->nwarm, sizeof(*ld->lat_ns));
        ld->late_ns = calloc(ld->ntotal - ld->nwarm, sizeof(*ld->late_ns));
        ld->held = calloc(ld->ntotal - ld->nwarm, 1);
        ld->tfd = timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC);
        if (!ld->lat_ns || !ld->late_ns || !ld->held)
            bench_die("out of memory");
        if (ld->tfd < 0 || uv_poll_init(ld->loop, &ld->tick, ld->tfd) < 0)
            bench_die("timerfd: %s", strerror(errno));
        ld->tick.data = ld;
        if (uv_poll_start(&ld->tick, UV_READABLE, open_tick) < 0)
            bench_die("uv_poll_start failed");
    }
    for (i = 0; i < LOAD_CONNS; i++) {
        struct load_conn *lc = &ld->conns[i];
        lc->ld = ld;
        lc->next_k = (uint64_t)i;
        if (njobs)
            lc->reqlen = (size_t)snprintf(lc->req, sizeof lc->req,
                                          "{\"jsonrpc\":\"2.0\",\"id\":%d,\"method\":\"%s\","
                                          "\"params\":{\"job\":%lld}}\n",
                                          i + 1, method, (long long)jobs[(size_t)i % njobs]);
        else
            lc->reqlen = (size_t)snprintf(lc->req, sizeof lc->req,
                                          "{\"jsonrpc\":\"2.0\",\"id\":%d,\"method\":\"%s\"}\n",
                                          i + 1, method);
        uv_tcp_init(ld->loop, &lc->tcp);
        lc->tcp.data = lc;
        lc->connect.data = lc;
        if (uv_tcp_connect(&lc->connect, &lc->tcp, (const struct sockaddr *)&a,
                           load_on_connect) < 0)
            bench_die("uv_tcp_connect failed");
    }
    uv_run(ld->loop, UV_RUN_DEFAULT);
    out->requests = ld->nlat;
    out->errors = ld->errors;
    out->window_s = (double)(ld->stop - ld->start) / 1e9;
    out->rps = (double)ld->nlat / out->window_s;
    out->daemon_cpu_s = ld->daemon_cpu1 - ld->daemon_cpu0;
    out->bench_cpu_s = ld->bench_cpu1 - ld->bench_cpu0;
    out->daemon_wait_s = ld->daemon_wait1 - ld->daemon_wait0;
    if (rate > 0) {
        out->rate = rate;
        open_lateness(ld, out);
        close(ld->tfd);
    }
    qsort(ld->lat_ns, ld->nlat, sizeof(*ld->lat_ns), cmp_u64);
    out->p50_ms = quantile_ms(ld->lat_ns, ld->nlat, 0.5);
    out->p99_ms = quantile_ms(ld->lat_ns, ld->nlat, 0.99);
    out->max_ms = quantile_ms(ld->lat_ns, ld->nlat, 1);
    free(ld->lat_ns);
    free(ld->late_ns);
    free(ld->held);
    free(ld);
}
