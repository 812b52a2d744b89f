/* bench_daemon.c: meshtuned as a client sees it: a real daemon on a free loopback port with a
 * temporary state directory and an explicit number of Gmsh workers (`--workers N`, default 1),
 * driven over its JSON-RPC line protocol.
 *   1. a job's wall time (job.submit to job.done) against the mesher's own time: the sum of
 *      its meshing times (evaluations.mesh_ms of the evaluations it meshed, the reference mesh
 *      included, read from the SQLite file after the daemon stopped) divided by the number of
 *      workers, which is the least wall time N workers could take. overhead = wall / (sum / N)
 *      - 1, so idle workers (a generation narrower than the pool, the reference mesh that
 *      runs alone) count as overhead; target <= 5 %. The same job runs first on workers that
 *      give every evaluation a fresh child (adapter "gmsh-fresh": the worker's
 *      --fresh-children), then on the default ones, whose children serve several requests of
 *      the settings that allow it (adapters/worker_zygote.c): both overheads, and the ratio of
 *      the wall times, from the same run;
 *   2. the identical job resubmitted (every candidate a store hit): wall time < 1% of the first;
 *   3. job.get, then job.list, from 100 connections on one libuv loop, one request outstanding
 *      per connection, while another job runs (one that cannot end within the window): target
 *      >= 20,000 requests/s with p99 < 5 ms each, i.e. a rate and the latency at that rate.
 *      Each method is loaded twice. First in a closed loop (every connection sends its next
 *      request when its answer arrives): that gives the most the daemon answers per second,
 *      the rate target's figure, but its latency only says how deep the queue is at
 *      saturation: 100 requests are always outstanding, so by Little's law the mean latency
 *      is 100 / rate (38 k/s: 2.6 ms) whatever the daemon does; it is printed as info. Then in
 *      an open loop at the target rate (wrk2's way: requests due on a fixed schedule, 20,000/s
 *      spread over the 100 connections, each latency counted from the request's due time, so
 *      a request that waits for its connection's previous answer counts that wait and a
 *      stalled daemon is not hidden by the requests it held back): its p99 is the latency
 *      target's figure, printed with the rate the sends achieved and their lateness against
 *      the schedule (the load generator's own, and the waits for a busy connection). Beside
 *      them, the same closed load asking for a method the daemon does not know (parse,
 *      dispatch, an error line, the write: the floor any request costs), and this benchmark's
 *      own CPU per request: on a shared 2-core machine the load generator competes with the
 *      daemon, so its ceiling is printed too;
 *   4. status under 50 concurrent jobs (queued or running, in 4 projects): job.get of one of
 *      them per request from 100 connections: p99 < 20 ms, in the closed loop (the target
 *      names no rate; a queue of 100 at saturation is the harder case), and, printed as info,
 *      in the open loop at 20,000/s.
 * `--part jobs|get|status` runs only one of (1, 2), (3), (4).
 * A timed-out attempt is stored with mesh_ms 0 though the mesher ran for the whole timeout, so
 * (1) is also printed counting those attempts at their timeout; (1) and (3) also print the
 * daemon process's own CPU time, which the other tenants of a shared machine do not inflate.
 * Figures are ratios measured in the same run, since the machine is shared. Run from the
 * repository root; $BUILD names the build folder (default "build"). Traffic is 127.0.0.1 only.
 */
#define _XOPEN_SOURCE 700 /* nftw */
#include <errno.h>
#include <ftw.h>
#include <signal.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <jansson.h>
#include <sqlite3.h>
#include <uv.h>

#include "../util/buf.h"
#include "../util/file.h"
#include "../util/io.h"
#include "bench_result.h"
#include "daemon_load.h"

#define GEOMETRY "data/fillet.geo"
#define ADAPTER_FRESH "gmsh-fresh" /* the same worker with --fresh-children */
#define SEED_MAIN 7
#define SEED_LOAD 8      /* the job that runs while job.get is measured */
#define LOAD_SECONDS 5
#define JOB_TIMEOUT_S 900

#define TARGET_OVERHEAD 0.05
#define TARGET_RESUBMIT 0.01
#define TARGET_RPS 20000.0
#define TARGET_P99_MS 5.0
#define NJOBS_STATUS 50
#define TARGET_STATUS_P99_MS 20.0

static double now_ms(void)
{
    return (double)uv_hrtime() / 1e6;
}

static void die(const char *fmt, ...) __attribute__((format(printf, 1, 2), noreturn));

static char state_dir[64];
static pid_t daemon_pid = -1;

static int rm_entry(const char *path, const struct stat *sb, int flag, struct FTW *ftw)
{
    (void)sb;
    (void)flag;
    (void)ftw;
    return remove(path);
}

static void cleanup(void)
{
    if (daemon_pid > 0) {
        kill(daemon_pid, SIGKILL);
        waitpid(daemon_pid, NULL, 0);
        daemon_pid = -1;
    }
    if (state_dir[0])
        nftw(state_dir, rm_entry, 16, FTW_DEPTH | FTW_PHYS);
    state_dir[0] = 0;
}

static void die(const char *fmt, ...)
{
    va_list ap;
    fputs("bench_daemon: ", stderr);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
    if (state_dir[0]) {
        char cmd[128];
        snprintf(cmd, sizeof cmd, "tail -n 20 %s/daemon.log >&2", state_dir);
        if (system(cmd) != 0)
            fputs("bench_daemon: (no daemon log)\n", stderr);
    }
    cleanup();
    exit(1);
}

void bench_die(const char *fmt, ...)
{
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    die("%s", msg);
}

static char *read_file(const char *path)
{
    char *buf;
    size_t len;
    int rc = file_read(path, 0, &buf, &len);
    if (rc < 0)
        die("%s: %s", path, strerror(-rc));
    return buf;
}

/* ---- the daemon process ---- */

/* Starts $BUILD/meshtuned on 127.0.0.1:0 in the temporary state directory; returns its port. */
/* Starts meshtuned with a registry that gives the gmsh adapter exactly `workers` instances. */
static int daemon_start(const char *build, unsigned workers, const char *worker_policy,
                        const char *worker_nice)
{
    char bin[512], port_file[128], log[128], registry[128], worker[512];
    double deadline;
    snprintf(bin, sizeof bin, "%s/meshtuned", build);
    snprintf(port_file, sizeof port_file, "%s/port", state_dir);
    snprintf(log, sizeof log, "%s/daemon.log", state_dir);
    snprintf(registry, sizeof registry, "%s/adapters.json", state_dir);
    if (!realpath(build, worker))
        die("%s: %s", build, strerror(errno));
    strncat(worker, "/meshtune-worker-gmsh", sizeof worker - strlen(worker) - 1);
    json_t *reg = json_pack("{s:[{s:s, s:s, s:i}, {s:s, s:s, s:[s], s:i}]}", "adapters", "name",
                            "gmsh", "executable", worker, "instances", (int)workers, "name",
                            ADAPTER_FRESH, "executable", worker, "args", "--fresh-children",
                            "instances", (int)workers);
    if (!reg || json_dump_file(reg, registry, 0) != 0)
        die("cannot write %s", registry);
    json_decref(reg);
    daemon_pid = fork();
    if (daemon_pid < 0)
        die("fork: %s", strerror(errno));
    if (daemon_pid == 0) {
        /* A session of its own, as systemd starts the daemon (systemd/meshtuned.service): its
         * workers' default scheduling depends on it (daemon/config.h), and a service is what
         * these figures are for. */
        (void)setsid();
        FILE *err = freopen(log, "a", stderr);
        if (!err || !freopen("/dev/null", "w", stdout))
            _exit(127);
        char *args[16] = {bin, "--state-dir", state_dir, "--listen", "127.0.0.1:0",
                          "--port-file", port_file, "--adapters", registry};
        int n = 9;
        if (worker_policy) {
            args[n++] = "--worker-policy";
            args[n++] = (char *)worker_policy;
        }
        if (worker_nice) {
            args[n++] = "--worker-nice";
            args[n++] = (char *)worker_nice;
        }
        execv(bin, args);
        fprintf(stderr, "exec %s: %s\n", bin, strerror(errno));
        _exit(127);
    }
    deadline = now_ms() + 30000;
    while (now_ms() < deadline) {
        int status;
        FILE *f;
        if (waitpid(daemon_pid, &status, WNOHANG) == daemon_pid) {
            daemon_pid = -1;
            die("meshtuned exited during start-up (status %d)", status);
        }
        f = fopen(port_file, "r");
        if (f) {
            int port = 0;
            int ok = fscanf(f, "%d", &port) == 1 && port > 0;
            fclose(f);
            if (ok)
                return port;
        }
        usleep(20000);
    }
    die("meshtuned did not write its port file within 30 s");
}

/* SIGTERM, as an operator stops it; returns its exit status. */
static int daemon_stop(void)
{
    int status = -1;
    kill(daemon_pid, SIGTERM);
    if (waitpid(daemon_pid, &status, 0) != daemon_pid)
        status = -1;
    daemon_pid = -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

/* ---- a blocking line client for the control connection ---- */

struct client {
    int fd;
    struct buf in; /* what the daemon sent that is not a whole line yet */
    json_int_t next_id;
};

static void client_open(struct client *c, int port)
{
    struct sockaddr_in a = {.sin_family = AF_INET, .sin_port = htons((uint16_t)port)};
    int one = 1;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    memset(c, 0, sizeof(*c));
    c->fd = socket(AF_INET, SOCK_STREAM, 0);
    if (c->fd < 0 || connect(c->fd, (struct sockaddr *)&a, sizeof a) < 0)
        die("connect 127.0.0.1:%d: %s", port, strerror(errno));
    setsockopt(c->fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
}

static void client_close(struct client *c)
{
    close(c->fd);
    buf_free(&c->in);
}

/* The next line from the daemon, parsed (new reference). */
static json_t *client_read(struct client *c)
{
    for (;;) {
        char *nl = c->in.len ? memchr(c->in.data, '\n', c->in.len) : NULL;
        ssize_t n;
        if (nl) {
            size_t linelen = (size_t)(nl - c->in.data);
            json_error_t je;
            json_t *m = json_loadb(c->in.data, linelen, 0, &je);
            if (!m)
                die("daemon sent bad JSON: %s", je.text);
            buf_consume(&c->in, linelen + 1);
            return m;
        }
        if (buf_reserve(&c->in, 65536) < 0)
            die("out of memory");
        n = read(c->fd, c->in.data + c->in.len, c->in.cap - c->in.len - 1);
        if (n <= 0)
            die("daemon closed the connection");
        buf_added(&c->in, (size_t)n);
    }
}

static void client_send(struct client *c, const char *method, json_t *params)
{
    json_t *req = json_pack("{s:s, s:I, s:s}", "jsonrpc", "2.0", "id", ++c->next_id, "method",
                            method);
    char *line;
    size_t len;
    int rc;
    if (params)
        json_object_set_new(req, "params", params);
    line = json_dumps(req, JSON_COMPACT);
    json_decref(req);
    len = strlen(line);
    line[len++] = '\n'; /* replaces the NUL; json_dumps's buffer holds len + 1 bytes */
    if ((rc = io_write_all(c->fd, line, len)) < 0)
        die("write to daemon: %s", strerror(-rc));
    free(line);
}

/* Calls `method` (takes ownership of params) and returns its result (new reference);
 * notifications that arrive meanwhile are dropped. */
static json_t *client_call(struct client *c, const char *method, json_t *params)
{
    client_send(c, method, params);
    for (;;) {
        json_t *m = client_read(c), *id = json_object_get(m, "id"), *r;
        if (!json_is_integer(id) || json_integer_value(id) != c->next_id) {
            json_decref(m);
            continue;
        }
        r = json_object_get(m, "result");
        if (!r) {
            char *s = json_dumps(json_object_get(m, "error"), JSON_COMPACT);
            die("%s: %s", method, s ? s : "no result");
        }
        json_incref(r);
        json_decref(m);
        return r;
    }
}

static json_int_t job_submit(struct client *c, const char *geo, const char *adapter, int seed)
{
    json_t *spec = json_pack("{s:s, s:s, s:{s:s, s:s}, s:{s:f}, s:{s:s}, s:i}", "project",
                             "bench", "adapter", adapter, "geometry", "format", "geo", "content",
                             geo, "metric", "size", 0.1, "ga", "preset", "fast", "seed", seed);
    json_t *r = client_call(c, "job.submit", spec);
    json_int_t id = json_integer_value(json_object_get(r, "job"));
    json_decref(r);
    return id;
}

/* Watches `job` and returns when its job.done arrives; the state it ended in is copied. */
static void job_wait_done(struct client *c, json_int_t job, char *state, size_t statelen)
{
    double deadline = now_ms() + JOB_TIMEOUT_S * 1e3;
    json_decref(client_call(c, "job.watch", json_pack("{s:I}", "job", job)));
    while (now_ms() < deadline) {
        json_t *m = client_read(c), *p = json_object_get(m, "params");
        const char *method = json_string_value(json_object_get(m, "method"));
        if (method && !strcmp(method, "job.done") &&
            json_integer_value(json_object_get(p, "job")) == job) {
            snprintf(state, statelen, "%s",
                     json_string_value(json_object_get(p, "state")) ? json_string_value(json_object_get(p, "state")) : "?");
            json_decref(m);
            return;
        }
        json_decref(m);
    }
    die("job %lld did not finish within %d s", (long long)job, JOB_TIMEOUT_S);
}

/* The load average over the last minute, for the figures' context. */
static double loadavg(void)
{
    double l = -1;
    FILE *f = fopen("/proc/loadavg", "r");
    if (f) {
        if (fscanf(f, "%lf", &l) != 1)
            l = -1;
        fclose(f);
    }
    return l;
}

struct job_run {
    json_int_t id;
    double wall_ms, daemon_cpu_s;
    char state[32];
    json_int_t meshes, cached, clones, failures, generations;
    double best_score;
};

static void job_run(struct client *c, const char *geo, const char *adapter, int seed,
                    struct job_run *out)
{
    json_t *r;
    double t0, cpu0;
    memset(out, 0, sizeof(*out));
    cpu0 = load_cpu_seconds(daemon_pid);
    t0 = now_ms();
    out->id = job_submit(c, geo, adapter, seed);
    job_wait_done(c, out->id, out->state, sizeof out->state);
    out->wall_ms = now_ms() - t0;
    out->daemon_cpu_s = load_cpu_seconds(daemon_pid) - cpu0;
    r = client_call(c, "job.result", json_pack("{s:I}", "job", out->id));
    out->meshes = json_integer_value(json_object_get(r, "meshes"));
    out->cached = json_integer_value(json_object_get(r, "cached"));
    out->clones = json_integer_value(json_object_get(r, "clones"));
    out->failures = json_integer_value(json_object_get(r, "failures"));
    out->generations = json_integer_value(json_object_get(r, "generations"));
    out->best_score = json_number_value(json_object_get(json_object_get(r, "best"), "score"));
    json_decref(r);
}

/* ---- the store, read after the daemon stopped ---- */

struct meshing {
    long long evals, null_ms, ok, timeouts, other_failures;
    double mesh_ms, score_ms;
    double timeout_ms; /* mesher time of the attempts the worker killed at the timeout */
};

/* The evaluations `job` meshed itself (first_job): count and summed worker-side times. */
static void store_meshing(sqlite3 *db, json_int_t job, struct meshing *out)
{
    sqlite3_stmt *st;
    const char *sql = "SELECT count(*), total(mesh_ms), total(score_ms), "
                      "sum(mesh_ms IS NULL), sum(status = 'ok') "
                      "FROM evaluations WHERE first_job = ?";
    memset(out, 0, sizeof(*out));
    if (sqlite3_prepare_v2(db, sql, -1, &st, NULL) != SQLITE_OK)
        die("sqlite: %s", sqlite3_errmsg(db));
    sqlite3_bind_int64(st, 1, job);
    if (sqlite3_step(st) == SQLITE_ROW) {
        out->evals = sqlite3_column_int64(st, 0);
        out->mesh_ms = sqlite3_column_double(st, 1);
        out->score_ms = sqlite3_column_double(st, 2);
        out->null_ms = sqlite3_column_int64(st, 3);
        out->ok = sqlite3_column_int64(st, 4);
    }
    sqlite3_finalize(st);
    /* A timed-out attempt is stored with mesh_ms 0, but the mesher ran for the whole timeout
     * (adapters/worker.c kills it then and answers "timeout after T s"). */
    if (sqlite3_prepare_v2(db, "SELECT reason FROM evaluations WHERE first_job = ? AND "
                               "status = 'failed'", -1, &st, NULL) != SQLITE_OK)
        die("sqlite: %s", sqlite3_errmsg(db));
    sqlite3_bind_int64(st, 1, job);
    while (sqlite3_step(st) == SQLITE_ROW) {
        const char *reason = (const char *)sqlite3_column_text(st, 0);
        double t;
        if (reason && sscanf(reason, "timeout after %lf s", &t) == 1) {
            out->timeouts++;
            out->timeout_ms += t * 1e3;
        } else {
            out->other_failures++;
        }
    }
    sqlite3_finalize(st);
}

static const char *verdict(int ok)
{
    return ok ? "meets target" : "BELOW TARGET";
}

static void usage_exit(void)
{
    fprintf(stderr, "usage: bench_daemon [--workers N] [--part jobs|get|status] "
                    "[--worker-policy P] [--worker-nice N]\n  (--workers: 1..64 Gmsh workers, "
                    "default 1; --part: default every part; --worker-policy,\n  --worker-nice: "
                    "the daemon's, to compare the workers' priorities)\n");
    exit(2);
}

/* A job that runs until cancelled: the GA has no generation bound it can reach within a load
 * window and never converges. */
static json_int_t submit_endless(struct client *c, const char *geo, const char *project,
                                 int seed)
{
    json_t *spec = json_pack("{s:s, s:{s:s, s:s}, s:{s:f}, s:{s:s, s:{s:i, s:i, s:i}}, s:i}",
                             "project", project, "geometry", "format", "geo", "content", geo,
                             "metric", "size", 0.1, "ga", "preset", "fast", "overrides",
                             "max_generations", 10000, "converge_n", 0, "max_iterations", 0, "seed", seed);
    json_t *r = client_call(c, "job.submit", spec);
    json_int_t id = json_integer_value(json_object_get(r, "job"));
    json_decref(r);
    return id;
}

static char *job_state(struct client *c, json_int_t job, char *state, size_t len)
{
    json_t *r = client_call(c, "job.get", json_pack("{s:I}", "job", job));
    snprintf(state, len, "%s",
             json_is_string(json_object_get(r, "state")) ? json_string_value(json_object_get(r, "state")) : "?");
    json_decref(r);
    return state;
}

static void wait_running(struct client *c, json_int_t job)
{
    char st[32];
    double deadline = now_ms() + 60000;
    while (strcmp(job_state(c, job, st, sizeof st), "running")) {
        if (now_ms() > deadline)
            die("job %lld not running after 60 s (%s)", (long long)job, st);
        usleep(10000);
    }
}

/* Whether an open-loop run went out on its schedule (within 1 %): otherwise its latencies
 * are not those of the rate asked for. */
static int schedule_held(const struct load_result *lr)
{
    return lr->sent_rps >= 0.99 * lr->rate;
}

/* Whether a run meets a p99 target: an open-loop one only at its rate, without errors. */
static int p99_met(const struct load_result *lr, double p99_target)
{
    return lr->p99_ms < p99_target && lr->errors == 0 && (!lr->rate || schedule_held(lr));
}

/* Prints one load's figures; rate target 0: none (a floor, printed for context). */
static void load_print(const char *what, const struct load_result *lr, double rps_target,
                       double p99_target, int expect_errors)
{
    int ok_errors = expect_errors ? lr->errors == lr->requests : lr->errors == 0;
    printf("%s: %zu requests in %.2f s, %zu error answers%s\n", what, lr->requests,
           lr->window_s, lr->errors, expect_errors ? " (expected: all)" : "");
    if (lr->rate > 0) {
        printf("  open loop at %.0f requests/s, latency from each request's due time: sent at "
               "%.0f/s (%.3fx of the schedule, %s), answered at %.0f/s\n", lr->rate,
               lr->sent_rps, lr->sent_rps / lr->rate,
               schedule_held(lr) ? "its rate held" : "its rate NOT HELD", lr->rps);
        printf("  sends late against the schedule: p50 %.3f ms, p99 %.3f ms, max %.2f ms; %zu "
               "requests (%.2f%%) were due while their connection still waited for its "
               "previous answer (that wait counted); the others' p99 %.3f ms (the load "
               "generator's own lateness)\n",
               lr->late_p50_ms, lr->late_p99_ms, lr->late_max_ms, lr->held,
               100.0 * (double)lr->held / (double)lr->requests, lr->gen_late_p99_ms);
    } else {
        printf("  closed loop, %d connections: %.0f requests/s", LOAD_CONNS, lr->rps);
        if (rps_target > 0)
            printf("; target >= %.0f: %.2fx of target, %s", rps_target, lr->rps / rps_target,
                   verdict(lr->rps >= rps_target && ok_errors));
        printf("\n");
    }
    printf("  latency p50 %.2f ms, p99 %.2f ms, max %.2f ms", lr->p50_ms, lr->p99_ms,
           lr->max_ms);
    if (p99_target > 0)
        printf("; p99 target < %.0f ms: %.2fx of target, %s", p99_target,
               lr->p99_ms / p99_target, verdict(p99_met(lr, p99_target)));
    else if (!lr->rate)
        printf(" (a closed loop's mean is %d connections / rate = %.2f ms: its latency is its "
               "queue)", LOAD_CONNS, 1e3 * LOAD_CONNS / lr->rps);
    printf("\n  CPU: daemon %.2f s (%.0f%% of a core, %.1f us per request, so ~%.0f/s on a free "
           "core); this load generator %.2f s (%.1f us per request: its own ceiling ~%.0f/s on "
           "a free core)\n",
           lr->daemon_cpu_s, 100 * lr->daemon_cpu_s / lr->window_s,
           1e6 * lr->daemon_cpu_s / (double)lr->requests, (double)lr->requests / lr->daemon_cpu_s,
           lr->bench_cpu_s, 1e6 * lr->bench_cpu_s / (double)lr->requests,
           (double)lr->requests / lr->bench_cpu_s);
    printf("  the daemon's loop waited for a CPU %.2f s (%.0f%% of the window, %.1f us per "
           "request)\n",
           lr->daemon_wait_s, 100 * lr->daemon_wait_s / lr->window_s,
           1e6 * lr->daemon_wait_s / (double)lr->requests);
}

struct jobs_runs {
    struct job_run fresh, first, again;
};

static void part_jobs(struct client *c, const char *geo, struct jobs_runs *r)
{
    job_run(c, geo, ADAPTER_FRESH, SEED_MAIN, &r->fresh);
    job_run(c, geo, "gmsh", SEED_MAIN, &r->first);
    job_run(c, geo, "gmsh", SEED_MAIN, &r->again);
    if (strcmp(r->fresh.state, "done") || strcmp(r->first.state, "done") ||
        strcmp(r->again.state, "done"))
        die("jobs ended %s, %s and %s, not done", r->fresh.state, r->first.state,
            r->again.state);
}

/* Prints one job's wall time against its meshing time; returns the overhead. */
static double job_overhead_print(sqlite3 *db, unsigned workers, const struct job_run *run,
                                 const char *what, struct meshing *mm)
{
    store_meshing(db, run->id, mm);
    /* The least wall time `workers` workers could take is the mesher's time divided among
     * them; anything above it (idle workers included) is overhead. */
    double floor_ms = mm->mesh_ms / workers;
    double overhead = run->wall_ms / floor_ms - 1;
    double busy = (mm->mesh_ms + mm->timeout_ms) / workers, rest = run->wall_ms - busy;
    printf("job %lld (%s): %lld meshes + %lld cached + %lld GA clones, %lld failures, "
           "%lld generations, best %.4f\n",
           (long long)run->id, what, (long long)run->meshes, (long long)run->cached,
           (long long)run->clones, (long long)run->failures, (long long)run->generations,
           run->best_score);
    printf("  store: %lld evaluations meshed by it (reference mesh included, %lld ok, %lld "
           "without mesh_ms); sum mesh_ms %.1f ms (%.2f ms per evaluation)\n",
           mm->evals, mm->ok, mm->null_ms, mm->mesh_ms, mm->mesh_ms / (double)mm->evals);
    printf("  wall time submit -> job.done %.1f ms\n", run->wall_ms);
    printf("  overhead wall / (sum mesh_ms / %u workers) - 1 = %.2f%%; target <= %.0f%%: "
           "%.2fx of target, %s\n",
           workers, 100 * overhead, 100 * TARGET_OVERHEAD, overhead / TARGET_OVERHEAD,
           verdict(overhead <= TARGET_OVERHEAD));
    printf("  of which: %lld timed-out attempts = %.1f ms of mesher time stored as mesh_ms 0; "
           "%lld other failures; scoring (score_ms) %.1f ms\n",
           mm->timeouts, mm->timeout_ms, mm->other_failures, mm->score_ms);
    printf("  counting timed-out attempts as meshing: (wall - (mesh + timeouts) / N) / ((mesh + "
           "timeouts) / N) = %.2f%% (%.1f ms, %.2f ms per evaluation; %.2f%% of the ok meshes' "
           "time); %.2fx of target, %s\n",
           100 * rest / busy, run->wall_ms - busy, (run->wall_ms - busy) / (double)mm->evals,
           100 * rest / floor_ms, rest / busy / TARGET_OVERHEAD,
           verdict(rest / busy <= TARGET_OVERHEAD));
    printf("  daemon process CPU during the job %.1f ms (%.2f ms per evaluation); the rest of "
           "the gap is outside the daemon process (worker, evaluation child, pipes, CPU "
           "contention)\n",
           1e3 * run->daemon_cpu_s, 1e3 * run->daemon_cpu_s / (double)mm->evals);
    return overhead;
}

static void part_jobs_report(sqlite3 *db, unsigned workers, const struct jobs_runs *r)
{
    struct meshing mm_fresh, mm, mm_again;
    double fresh = job_overhead_print(db, workers, &r->fresh, "every evaluation in a fresh "
                                      "child, --fresh-children", &mm_fresh);
    double overhead = job_overhead_print(db, workers, &r->first, "the default workers: a child "
                                         "serves several requests of algorithms 1, 2, 5, 6",
                                         &mm);
    printf("default against fresh children, same job: wall %.2fx (%.1f against %.1f ms), sum "
           "of mesh_ms %.2fx, overhead %+.1f against %+.1f %%; the same best: %s\n",
           r->first.wall_ms / r->fresh.wall_ms, r->first.wall_ms, r->fresh.wall_ms,
           mm.mesh_ms / mm_fresh.mesh_ms, 100 * overhead, 100 * fresh,
           r->first.best_score == r->fresh.best_score ? "yes" : "NO");
    store_meshing(db, r->again.id, &mm_again);
    double resub = r->again.wall_ms / r->first.wall_ms;
    printf("job %lld (identical resubmission): %lld meshes, %lld cached, %lld clones, "
           "best %.4f, %lld evaluations meshed by it in the store\n",
           (long long)r->again.id, (long long)r->again.meshes, (long long)r->again.cached,
           (long long)r->again.clones, r->again.best_score, mm_again.evals);
    printf("  wall time %.2f ms = %.3f%% of the original; target < %.0f%%: %.2fx of target, "
           "%s\n",
           r->again.wall_ms, 100 * resub, 100 * TARGET_RESUBMIT, resub / TARGET_RESUBMIT,
           verdict(resub < TARGET_RESUBMIT && r->again.meshes == 0));
    char name[96];
    snprintf(name, sizeof name, "daemon overhead over the mesher, %u worker(s)", workers);
    bench_result(name, "<= 5 %", overhead <= TARGET_OVERHEAD ? BENCH_MET : BENCH_MISSED,
                 "%.1f %%", 100 * overhead);
    snprintf(name, sizeof name, "  the same, fresh children, %u worker(s)", workers);
    bench_result(name, NULL, BENCH_INFO, "%.1f %%", 100 * fresh);
    bench_result("job wall time, default / fresh children", NULL, BENCH_INFO, "%.2fx",
                 r->first.wall_ms / r->fresh.wall_ms);
    bench_result("identical resubmission / original", "< 1 %",
                 resub < TARGET_RESUBMIT && r->again.meshes == 0 ? BENCH_MET : BENCH_MISSED,
                 "%.2f %%", 100 * resub);
}

/* One method's two loads (the closed loop's saturation, the open loop at the target rate)
 * printed, with their RESULT lines. */
static void get_report(const char *method, const struct load_result *sat,
                       const struct load_result *at)
{
    char what[96], name[96];
    snprintf(what, sizeof what, "%s, saturation", method);
    load_print(what, sat, TARGET_RPS, 0, 0);
    snprintf(what, sizeof what, "%s, at the target rate", method);
    load_print(what, at, 0, TARGET_P99_MS, 0);
    snprintf(name, sizeof name, "%s rate, 100 connections, job running", method);
    bench_result(name, ">= 20000/s", sat->rps >= TARGET_RPS && sat->errors == 0 ? BENCH_MET
                                                                                : BENCH_MISSED,
                 "%.0f/s", sat->rps);
    snprintf(name, sizeof name, "%s p99 at 20000/s, 100 connections, job running", method);
    bench_result(name, "< 5 ms", p99_met(at, TARGET_P99_MS) ? BENCH_MET : BENCH_MISSED,
                 "%.2f ms", at->p99_ms);
    snprintf(name, sizeof name, "  %s p99 at saturation (closed loop, %.0f/s)", method,
             sat->rps);
    bench_result(name, NULL, BENCH_INFO, "%.2f ms", sat->p99_ms);
}

static void part_get(struct client *c, int port, const char *geo)
{
    struct load_result get, list, floor, get_at, list_at;
    char before[32], after[32];
    double load0 = loadavg();
    json_int_t job = submit_endless(c, geo, "bench", SEED_LOAD);
    wait_running(c, job);
    load_run(port, daemon_pid, "job.get", &job, 1, LOAD_SECONDS, 0, &get);
    load_run(port, daemon_pid, "job.get", &job, 1, LOAD_SECONDS, TARGET_RPS, &get_at);
    load_run(port, daemon_pid, "job.list", NULL, 0, LOAD_SECONDS, 0, &list);
    load_run(port, daemon_pid, "job.list", NULL, 0, LOAD_SECONDS, TARGET_RPS, &list_at);
    load_run(port, daemon_pid, "bench.no_such_method", NULL, 0, LOAD_SECONDS, 0, &floor);
    job_state(c, job, after, sizeof after);
    snprintf(before, sizeof before, "running");
    json_decref(client_call(c, "job.cancel", json_pack("{s:I}", "job", job)));
    printf("%d connections, %d s per load, while job %lld ran (state before: %s, after: %s); "
           "%ld cores, load average %.2f before, %.2f after\n",
           LOAD_CONNS, LOAD_SECONDS, (long long)job, before, after, sysconf(_SC_NPROCESSORS_ONLN),
           load0, loadavg());
    if (strcmp(after, "running"))
        die("the load job ended during the load (%s): the figures are not under a running job",
            after);
    get_report("job.get", &get, &get_at);
    get_report("job.list", &list, &list_at);
    load_print("an unknown method (the floor of any request: parse, dispatch, error line, "
               "write)", &floor, 0, 0, 1);
    bench_result("job.get daemon CPU per request (saturation)", NULL, BENCH_INFO, "%.1f us",
                 1e6 * get.daemon_cpu_s / (double)get.requests);
    bench_result("job.get daemon CPU per request at 20000/s", NULL, BENCH_INFO, "%.1f us",
                 1e6 * get_at.daemon_cpu_s / (double)get_at.requests);
    bench_result("unknown method daemon CPU per request (the floor)", NULL, BENCH_INFO,
                 "%.1f us", 1e6 * floor.daemon_cpu_s / (double)floor.requests);
    bench_result("load generator alone, ceiling on a free core", NULL, BENCH_INFO, "%.0f/s",
                 (double)get.requests / get.bench_cpu_s);
}

static void part_status(struct client *c, int port, const char *geo)
{
    json_int_t jobs[NJOBS_STATUS];
    struct load_result lr, at;
    size_t running = 0, live = 0;
    char st[32], project[16];
    double load0 = loadavg();
    for (int i = 0; i < NJOBS_STATUS; i++) {
        snprintf(project, sizeof project, "status%d", i % 4); /* 16 jobs per project at most */
        jobs[i] = submit_endless(c, geo, project, 100 + i);
    }
    wait_running(c, jobs[0]);
    load_run(port, daemon_pid, "job.get", jobs, NJOBS_STATUS, LOAD_SECONDS, 0, &lr);
    load_run(port, daemon_pid, "job.get", jobs, NJOBS_STATUS, LOAD_SECONDS, TARGET_RPS, &at);
    for (int i = 0; i < NJOBS_STATUS; i++) {
        job_state(c, jobs[i], st, sizeof st);
        running += !strcmp(st, "running");
        live += !strcmp(st, "running") || !strcmp(st, "queued");
        json_decref(client_call(c, "job.cancel", json_pack("{s:I}", "job", jobs[i])));
    }
    printf("status under %d concurrent jobs (after the window: %zu running, %zu queued or "
           "running): job.get of job i %% %d on connection i, %d connections, %d s; load "
           "average %.2f before, %.2f after\n",
           NJOBS_STATUS, running, live, NJOBS_STATUS, LOAD_CONNS, LOAD_SECONDS, load0, loadavg());
    if (live != NJOBS_STATUS)
        die("only %zu of the %d jobs were still live after the window", live, NJOBS_STATUS);
    load_print("job.get, 50 jobs, saturation", &lr, 0, TARGET_STATUS_P99_MS, 0);
    load_print("job.get, 50 jobs, at 20000/s", &at, 0, TARGET_STATUS_P99_MS, 0);
    /* The closed loop's p99 stays the figure: a queue of 100 at saturation is the harder of
     * the two, and the target names no rate. */
    bench_result("status p99, 50 concurrent jobs", "< 20 ms",
                 p99_met(&lr, TARGET_STATUS_P99_MS) ? BENCH_MET : BENCH_MISSED, "%.2f ms",
                 lr.p99_ms);
    bench_result("  status p99 at 20000/s, 50 concurrent jobs", NULL, BENCH_INFO, "%.2f ms",
                 at.p99_ms);
}

int main(int argc, char **argv)
{
    unsigned workers = 1;
    const char *part = NULL, *worker_nice = NULL, *worker_policy = NULL;
    for (int i = 1; i < argc; i++) {
        char *end;
        if (!strcmp(argv[i], "--workers") && i + 1 < argc) {
            long v = strtol(argv[++i], &end, 10);
            if (*end || v < 1 || v > 64)
                usage_exit();
            workers = (unsigned)v;
        } else if (!strcmp(argv[i], "--worker-nice") && i + 1 < argc) {
            worker_nice = argv[++i];
        } else if (!strcmp(argv[i], "--worker-policy") && i + 1 < argc) {
            worker_policy = argv[++i];
        } else if (!strcmp(argv[i], "--part") && i + 1 < argc) {
            part = argv[++i];
            if (strcmp(part, "jobs") && strcmp(part, "get") && strcmp(part, "status"))
                usage_exit();
        } else {
            usage_exit();
        }
    }
    int do_jobs = !part || !strcmp(part, "jobs"), do_get = !part || !strcmp(part, "get"),
        do_status = !part || !strcmp(part, "status");
    const char *build = getenv("BUILD") && *getenv("BUILD") ? getenv("BUILD") : "build";
    char *geo = read_file(GEOMETRY), dbpath[128];
    struct client c;
    struct jobs_runs runs;
    sqlite3 *db;
    int port, rc;
    json_t *r;

    snprintf(state_dir, sizeof state_dir, "/tmp/bench-daemon-XXXXXX");
    if (!mkdtemp(state_dir)) {
        state_dir[0] = 0;
        die("mkdtemp: %s", strerror(errno));
    }
    signal(SIGPIPE, SIG_IGN);
    port = daemon_start(build, workers, worker_policy, worker_nice);
    client_open(&c, port);
    r = client_call(&c, "server.info", NULL);
    printf("bench_daemon: meshtuned %s on 127.0.0.1:%d, %u Gmsh worker(s) (%lld workers of "
           "every adapter; workers --worker-policy %s --worker-nice %s), %s, fast preset, "
           "S = 0.1, seed %d\n",
           json_string_value(json_object_get(r, "version")), port, workers,
           (long long)json_integer_value(json_object_get(json_object_get(r, "workers"), "total")),
           worker_policy ? worker_policy : "(default)", worker_nice ? worker_nice : "(default)",
           GEOMETRY, SEED_MAIN);
    json_decref(r);

    if (do_jobs)
        part_jobs(&c, geo, &runs);
    if (do_get)
        part_get(&c, port, geo);
    if (do_status)
        part_status(&c, port, geo);
    client_close(&c);

    rc = daemon_stop();
    if (do_jobs) {
        snprintf(dbpath, sizeof dbpath, "%s/meshtuned.db", state_dir);
        if (sqlite3_open_v2(dbpath, &db, SQLITE_OPEN_READONLY, NULL) != SQLITE_OK)
            die("%s: %s", dbpath, sqlite3_errmsg(db));
        part_jobs_report(db, workers, &runs);
        sqlite3_close(db);
    }
    printf("daemon stopped on SIGTERM with exit status %d%s\n", rc,
           rc == 0 ? "" : " (expected 0)");
    free(geo);
    cleanup();
    return rc == 0 ? 0 : 1;
}
