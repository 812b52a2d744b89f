/* bench_pool.c: what an evaluation costs through the pool (daemon/pool.c driving the real
 * meshtune-worker-gmsh) against the same meshing and scoring done in this process through the
 * Gmsh C API with no pool, on the bundled fillet and a small plate. Targets per evaluation:
 * at most 10 % over in-process on the fillet, at most 2 ms more on the plate. Also where the
 * isolation's time goes (a fork of this loaded process: the fork call, the child's page
 * faults, its exit), the throughput of 2 workers against 1, and what the sandbox
 * (adapters/sandbox.h) costs: the same evaluations and geometry loads through a worker started
 * with --no-sandbox, a flag only this benchmark uses. Beside the default worker, whose children
 * serve several requests of the settings that allow it (adapters/worker_zygote.c; these
 * requests are Gmsh's defaults, algorithm 6), the same evaluations through a worker with
 * --fresh-children, which gives each its own child. `bench_pool --overhead` stops after the
 * per-evaluation table.
 * Run from the repository root; $BUILD names the build folder (default "build").
 */
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <sys/mman.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gmshc.h>

#include "../adapters/adapter.h"
#include "../adapters/space.h"
#include "../daemon/config.h"
#include "../daemon/pool.h"
#include "../mesh/mesh.h"
#include "../mesh/metric.h"
#include "bench_result.h"

#define N_EVALS 40  /* timed evaluations per measurement */
#define N_WARMUP 4  /* first requests load the geometry in each worker */
#define N_ROUNDS 3  /* each figure is the best of this many rounds */
#define TARGET_SIZE 0.1

static const char *const geometries[] = {"data/fillet.geo", "tests/data/plate_hole_occ.geo"};

static double now_ms(void)
{
    return (double)uv_hrtime() / 1e6;
}

static double cpu_ms_of(const struct rusage *ru)
{
    return (ru->ru_utime.tv_sec + ru->ru_stime.tv_sec) * 1e3 +
           (ru->ru_utime.tv_usec + ru->ru_stime.tv_usec) / 1e3;
}

static double self_cpu_ms(void)
{
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    return cpu_ms_of(&ru);
}

/* CPU ms used so far by this process's children and grandchildren (the workers and their
 * geometry processes, which count the evaluation children they reaped) and by the evaluation
 * children still alive (the parked one, one serving several requests), from /proc: on a
 * loaded machine the wall clock mostly measures the other work, the CPU time does not. */
static double tree_cpu_ms(pid_t pid, int depth)
{
    char path[96], buf[4096];
    double ms = 0;
    if (depth > 0) {
        snprintf(path, sizeof path, "/proc/%d/stat", (int)pid);
        FILE *f = fopen(path, "r");
        if (f) {
            size_t n = fread(buf, 1, sizeof buf - 1, f);
            buf[n] = '\0';
            fclose(f);
            const char *p = strrchr(buf, ')');
            unsigned long u = 0, st = 0;
            long cu = 0, cs = 0;
            if (p && sscanf(p + 2, "%*c %*d %*d %*d %*d %*d %*u %*u %*u %*u %*u %lu %lu %ld %ld",
                            &u, &st, &cu, &cs) == 4)
                ms += (double)(u + st + (unsigned long)cu + (unsigned long)cs) * 1000.0 /
                      (double)sysconf(_SC_CLK_TCK);
        }
    }
    if (depth >= 3)
        return ms;
    snprintf(path, sizeof path, "/proc/%d/task/%d/children", (int)pid, (int)pid);
    FILE *f = fopen(path, "r");
    if (!f)
        return ms;
    int child;
    while (fscanf(f, "%d", &child) == 1)
        ms += tree_cpu_ms(child, depth + 1);
    fclose(f);
    return ms;
}

/* ---- in-process: the gmsh adapter itself (adapters/gmsh.c), as the worker calls it, without
 * its process, its fork per evaluation or its pipes ---- */

static void *handles[sizeof geometries / sizeof geometries[0]];
static struct space space;
static json_t *params; /* every parameter at its default, resolved as the worker resolves it */

static void inproc_init(void)
{
    const struct adapter_param *p;
    size_t n;
    char err[512];
    if (adapter_ops.init(1, (char *[]){"bench_pool", NULL}, err, sizeof err) != 0) {
        fprintf(stderr, "bench_pool: gmsh adapter: %s\n", err);
        exit(1);
    }
    p = adapter_ops.space(&n);
    if (space_copy(&space, p, n) != 0 ||
        space_resolve(&space, NULL, TARGET_SIZE, &params, err, sizeof err) != 0) {
        fprintf(stderr, "bench_pool: gmsh space: %s\n", err);
        exit(1);
    }
}

static void inproc_load(const char *path, int index)
{
    char err[512];
    if (adapter_ops.load(path, &handles[index], err, sizeof err) != 0) {
        fprintf(stderr, "bench_pool: %s: %s\n", path, err);
        exit(1);
    }
}

/* The mesh a previous evaluation left in geometry g's model goes first: a worker's evaluation
 * child always starts from an unmeshed model. */
static void inproc_clear(int g)
{
    int ierr = 0;
    gmshModelSetCurrent(handles[g], &ierr);
    gmshModelMeshClear(NULL, 0, &ierr);
}

/* Meshes geometry g through the adapter, then measures and scores it. */
static double inproc_eval(int g, struct metric_workspace *ws, size_t *nelems)
{
    struct mesh m;
    struct metric_stats st;
    struct metric_settings s;
    struct metric_score sc;
    char err[512];

    inproc_clear(g);
    mesh_init(&m);
    if (adapter_ops.mesh(handles[g], params, &m, err, sizeof err) != 0) {
        fprintf(stderr, "bench_pool: mesh: %s\n", err);
        exit(1);
    }
    metric_settings_default(&s);
    s.size = TARGET_SIZE;
    if (metric_measure_ws(&m, 0, ws, &st) != 0) {
        fprintf(stderr, "bench_pool: metric_measure failed\n");
        exit(1);
    }
    metric_score(&st, &s, &sc);
    *nelems = m.nelems;
    mesh_free(&m);
    return sc.total;
}

/* Mean milliseconds per in-process evaluation of geometry `g`. */
static double inproc_cpu_ms; /* CPU ms per evaluation of the last inproc_measure */

static double inproc_measure(int g, size_t *nelems)
{
    struct metric_workspace ws = METRIC_WORKSPACE_INIT;
    for (int i = 0; i < N_WARMUP; i++)
        inproc_eval(g, &ws, nelems);
    double t0 = now_ms(), c0 = self_cpu_ms();
    for (int i = 0; i < N_EVALS; i++)
        inproc_eval(g, &ws, nelems);
    double ms = (now_ms() - t0) / N_EVALS;
    inproc_cpu_ms = (self_cpu_ms() - c0) / N_EVALS;
    metric_workspace_free(&ws);
    return ms;
}

/* Where the isolation's time goes: each evaluation in a child forked from this process right
 * after loading, as the worker isolates its evaluations (PROTOCOL.md), with no pool, no pipes
 * and no JSON. Means per evaluation, in ms: the fork() call, the child's own evaluation and
 * its page faults, then its exit and reaping; returns the whole. Two more of the child's
 * figures say what the rest of its time is: the CPU of the same evaluation in a child that
 * first copied its heap and read one byte of every page it has mapped (so that no page is new
 * to its address space; not counted), and of a second evaluation in the same child. */
struct fork_split {
    double fork_ms, child_ms, exit_ms, minflt, child_cpu_ms, touched_cpu_ms, second_cpu_ms;
};

/* Copies the heap (MADV_POPULATE_WRITE: what copy-on-write would do at the first write, and
 * what the worker's parked child does), then reads one byte of every page of every readable
 * mapping but the stack and the kernel's. Copying every private writable mapping instead was
 * followed, in each of three runs, by an evaluation through the pool timing out later on. */
static void touch_every_page(void)
{
    FILE *f = fopen("/proc/self/maps", "r");
    char line[512];
    volatile unsigned sink = 0;
    while (f && fgets(line, sizeof line, f)) {
        unsigned long a, b;
        char perm[8];
        if (sscanf(line, "%lx-%lx %7s", &a, &b, perm) != 3 || perm[0] != 'r' ||
            strstr(line, "[stack]") || strstr(line, "[vvar") || strstr(line, "[vsyscall"))
            continue;
        if (strstr(line, "[heap]"))
            madvise((void *)a, b - a, 23 /* MADV_POPULATE_WRITE, Linux 5.14 */);
        for (unsigned long o = a; o < b; o += 4096)
            sink += *(volatile const unsigned char *)o;
    }
    if (f)
        fclose(f);
    (void)sink;
}

/* mode 0: one evaluation; 1: every page read first; 2: two evaluations, the second timed. */
static void fork_child(int g, int mode, int fd)
{
    double t[4] = {now_ms(), 0, 0, 0}, c0;
    struct metric_workspace ws = METRIC_WORKSPACE_INIT;
    struct rusage ru;
    size_t n;
    if (mode == 1)
        touch_every_page();
    if (mode == 2)
        inproc_eval(g, &ws, &n);
    getrusage(RUSAGE_SELF, &ru);
    c0 = cpu_ms_of(&ru);
    inproc_eval(g, &ws, &n);
    getrusage(RUSAGE_SELF, &ru);
    t[1] = now_ms();
    t[2] = (double)ru.ru_minflt;
    t[3] = cpu_ms_of(&ru) - c0;
    _exit(write(fd, t, sizeof t) == (ssize_t)sizeof t ? 0 : 1);
}

static double fork_measure(int g, struct fork_split *fs)
{
    double total = 0;
    inproc_clear(g); /* the worker's geometry process holds no mesh */
    memset(fs, 0, sizeof *fs);
    for (int mode = 0; mode < 3; mode++) {
        int evals = mode ? N_EVALS / 4 : N_EVALS;
        double t0 = now_ms(), cpu = 0;
        for (int i = 0; i < evals; i++) {
            int p[2];
            if (pipe(p) != 0) {
                fprintf(stderr, "bench_pool: pipe failed\n");
                exit(1);
            }
            double ta = now_ms();
            pid_t pid = fork();
            if (pid == 0)
                fork_child(g, mode, p[1]);
            double tb = now_ms(), t[4] = {0, 0, 0, 0};
            close(p[1]);
            int st;
            int got = pid > 0 && read(p[0], t, sizeof t) == (ssize_t)sizeof t;
            close(p[0]);
            if (pid < 0 || waitpid(pid, &st, 0) != pid || !WIFEXITED(st) ||
                WEXITSTATUS(st) != 0 || !got) {
                fprintf(stderr, "bench_pool: forked evaluation failed\n");
                exit(1);
            }
            cpu += t[3] / evals;
            if (mode)
                continue;
            fs->fork_ms += (tb - ta) / evals;
            fs->child_ms += (t[1] - t[0]) / evals;
            fs->exit_ms += (now_ms() - t[1]) / evals;
            fs->minflt += t[2] / evals;
        }
        if (mode == 0)
            total = (now_ms() - t0) / evals;
        *(mode == 0 ? &fs->child_cpu_ms : mode == 1 ? &fs->touched_cpu_ms : &fs->second_cpu_ms) =
            cpu;
    }
    return total;
}

/* ---- through the pool ---- */

struct batch {
    int left;
    int failed;
    double worker_ms;  /* sum of the workers' own mesh_ms + score_ms */
    double eval_cpu_ms; /* sum of the evaluations' own cpu_ms (from their request on) */
    double faults;     /* sum of their page_faults */
    int reused;        /* how many were served by a child that served a request before */
    json_int_t nelems;
};

static void on_done(const struct pool_result *r, void *data)
{
    struct batch *b = data;
    b->left--;
    if (r->status != POOL_OK) {
        fprintf(stderr, "bench_pool: evaluation failed: %s\n", r->reason);
        b->failed++;
        return;
    }
    if (!json_object_get(r->response, "mesh_ms"))
        return; /* a describe answer */
    b->worker_ms += json_number_value(json_object_get(r->response, "mesh_ms")) +
                    json_number_value(json_object_get(r->response, "score_ms"));
    b->eval_cpu_ms += json_number_value(json_object_get(r->response, "cpu_ms"));
    b->faults += (double)json_integer_value(json_object_get(r->response, "page_faults"));
    b->reused += json_integer_value(json_object_get(r->response, "reused")) > 0;
    b->nelems =
        json_integer_value(json_object_get(json_object_get(r->response, "stats"), "elements"));
}

/* geo NULL: "describe" requests, which the worker answers itself without forking or meshing.
 * All n are queued at once, so every worker of the adapter stays busy. */
static void run_batch(uv_loop_t *loop, struct pool *pool, const char *adapter, const char *geo,
                      int n, struct batch *b)
{
    memset(b, 0, sizeof *b);
    b->left = n;
    /* The pool arms each request's backstop timer from the loop's clock, which stood still
     * while this process measured without the loop (the forked children, the ceiling). */
    uv_update_time(loop);
    for (int i = 0; i < n; i++) {
        json_t *req = geo ? json_pack("{s:s, s:{s:s}, s:{s:f}, s:{}}", "op", "mesh", "geometry",
                                      "path", geo, "metric", "size", TARGET_SIZE, "params")
                          : json_pack("{s:s}", "op", "describe");
        if (pool_submit(pool, adapter, req, on_done, b) != 0) {
            fprintf(stderr, "bench_pool: pool_submit failed\n");
            exit(1);
        }
    }
    while (b->left > 0)
        uv_run(loop, UV_RUN_ONCE);
    if (b->failed) {
        fprintf(stderr, "bench_pool: %d evaluations failed\n", b->failed);
        exit(1);
    }
}

/* Wall milliseconds per evaluation through `adapter` (all its workers busy), and the workers'
 * own mean meshing + scoring time. */
static double pool_cpu_ms; /* CPU ms per evaluation of the last pool_measure, its processes' */
static double pool_eval_cpu_ms, pool_faults; /* the evaluations' own, from their request on */
static double pool_reused; /* the share of them served by a child that served one before */

static double pool_measure(uv_loop_t *loop, struct pool *pool, const char *adapter,
                           unsigned workers, const char *geo, double *worker_ms,
                           json_int_t *nelems)
{
    struct batch b;
    int n = N_EVALS * (int)workers;
    double t0 = now_ms(), c0 = tree_cpu_ms(getpid(), 0);
    run_batch(loop, pool, adapter, geo, n, &b);
    double ms = (now_ms() - t0) / n;
    pool_cpu_ms = (tree_cpu_ms(getpid(), 0) - c0) / n;
    *worker_ms = b.worker_ms / n;
    pool_eval_cpu_ms = b.eval_cpu_ms / n;
    pool_faults = b.faults / n;
    pool_reused = (double)b.reused / n;
    *nelems = b.nelems;
    return ms;
}

/* A request's latency through 1 worker when requests come one at a time with a pause between
 * them (PACE_MS), so that the parked child has finished its prefault when its request comes:
 * the request's own path, without the previous evaluation and the prefault sharing the CPUs.
 * Sets *eval_cpu to the evaluations' own mean CPU. Median ms. */
#define PACE_MS 40
static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static double paced_measure(uv_loop_t *loop, struct pool *pool, const char *geo,
                            double *eval_cpu)
{
    double ms[N_EVALS / 2], cpu = 0;
    struct batch b;
    for (int i = 0; i < N_EVALS / 2; i++) {
        usleep(PACE_MS * 1000);
        double t0 = now_ms();
        run_batch(loop, pool, "one", geo, 1, &b);
        ms[i] = now_ms() - t0;
        cpu += b.eval_cpu_ms;
    }
    qsort(ms, N_EVALS / 2, sizeof ms[0], cmp_double);
    *eval_cpu = cpu / (N_EVALS / 2);
    return ms[N_EVALS / 4];
}

/* --worker-policy, --worker-nice and --worker-affinity: unless given, those of a daemon that
 * leads its own session (systemd's), whose workers stay in its session as they stay in this
 * process's here. */
static int worker_policy = DAEMON_WORKER_POLICY_AUTO, worker_nice,
           worker_affinity = DAEMON_WORKER_AFFINITY_AUTO, worker_spread;

static void add_adapter_args(struct pool *pool, const char *name, const char *worker,
                             unsigned instances, char **args, size_t nargs)
{
    struct adapter_entry e = {.name = (char *)name, .executable = (char *)worker,
                              .instances = instances, .timeout_ms = 30000, .args = args,
                              .nargs = nargs, .batch = worker_policy, .nice = worker_nice,
                              .spread_cpus = worker_spread};
    char err[256];
    if (pool_add(pool, &e, err, sizeof err) != 0) {
        fprintf(stderr, "bench_pool: %s\n", err);
        exit(1);
    }
}

static void add_adapter(struct pool *pool, const char *name, const char *worker,
                        unsigned instances)
{
    add_adapter_args(pool, name, worker, instances, NULL, 0);
}

/* Wall milliseconds per request when every request loads its geometry afresh: a worker with
 * --cache 1 asked for the two geometries in turn (each load is a new sandboxed process). */
static double cold_measure(uv_loop_t *loop, struct pool *pool, const char *adapter,
                           char geo[][PATH_MAX])
{
    struct batch b;
    memset(&b, 0, sizeof b);
    int n = N_EVALS / 2;
    b.left = n;
    double t0 = now_ms();
    uv_update_time(loop); /* as in run_batch */
    for (int i = 0; i < n; i++) {
        json_t *req = json_pack("{s:s, s:{s:s}, s:{s:f}, s:{}}", "op", "mesh", "geometry",
                                "path", geo[i % 2], "metric", "size", TARGET_SIZE, "params");
        if (pool_submit(pool, adapter, req, on_done, &b) != 0) {
            fprintf(stderr, "bench_pool: pool_submit failed\n");
            exit(1);
        }
    }
    while (b.left > 0)
        uv_run(loop, UV_RUN_ONCE);
    if (b.failed) {
        fprintf(stderr, "bench_pool: %d evaluations failed\n", b.failed);
        exit(1);
    }
    return (now_ms() - t0) / n;
}

static void on_closed(struct pool *pool)
{
    (void)pool;
}

static double min2(double a, double b)
{
    return a < b ? a : b;
}

/* What the machine gives two processes right now: the same CPU-bound loop in 1 child, then in 2
 * at once. A speed-up of 2 workers can only be read against this ceiling. `as_workers`: the
 * loops under the workers' policy and nice, which decide how much of a shared machine's CPUs
 * they get; 0: as this process. */
static double spin_ms(int procs, int as_workers)
{
    pid_t pids[2];
    double t0 = now_ms();
    for (int p = 0; p < procs && p < 2; p++) {
        if ((pids[p] = fork()) == 0) {
            volatile double x = 0;
            if (as_workers)
                (void)batch_process_enter(worker_policy, worker_nice);
            for (long i = 0; i < 200000000L; i++)
                x += (double)i * 1e-9;
            _exit(x > 0 ? 0 : 1);
        }
    }
    /* Its own children only: the pool's workers are this process's children too, and libuv
     * reaps those. */
    for (int p = 0; p < procs && p < 2; p++)
        if (pids[p] > 0)
            waitpid(pids[p], NULL, 0);
    return now_ms() - t0;
}

static double machine_ceiling(void)
{
    double one = 1e9, two = 1e9;
    for (int r = 0; r < N_ROUNDS; r++) {
        one = min2(one, spin_ms(1, 0));
        two = min2(two, spin_ms(2, 0));
    }
    return 2.0 * one / two;
}

/* The cost of one evaluation through 1 worker against in-process meshing, and where the
 * isolation's time goes (the --overhead part). */
static void overhead_report(uv_loop_t *loop, struct pool *pool, char geo[][PATH_MAX],
                            const char *policy)
{
    double load[3] = {0, 0, 0};
    struct batch b;
    double rt = 1e9;
    for (int r = 0; r < N_ROUNDS; r++) {
        double t0 = now_ms();
        run_batch(loop, pool, "one", NULL, 10 * N_EVALS, &b);
        rt = min2(rt, (now_ms() - t0) / (10 * N_EVALS));
    }
    printf("pool round trip of a describe request (JSON, pipes, loop; no fork, no mesh): "
           "%.3f ms\n", rt);
    printf("%d evaluations per measurement after %d warm-up ones, in-process and through the "
           "worker in turn; in-process = the gmsh adapter's mesh + convert + score here, no "
           "pool; worker = 1 worker through the pool, in this process's session, "
           "worker policy: %s, worker nice %d\n", N_EVALS, N_WARMUP, policy, worker_nice);
    printf("%-30s %8s %10s %10s %8s %10s %-26s %-7s %8s %8s %8s %8s %8s %7s\n", "geometry",
           "elements", "in-proc ms", "worker ms", "ratio", "over ms", "target", "", "in cpu",
           "wk cpu", "ratio", "over", "eval cpu", "faults");
    for (int g = 0; g < 2; g++) {
        size_t ne_in = 0;
        json_int_t ne1 = 0;
        double in = 1e9, p1 = 1e9, w, in_cpu = 1e9, p1_cpu = 1e9, ev_cpu = 1e9, faults = 0;
        double fr = 1e9, fr_cpu = 1e9, fr_ev_cpu = 1e9, fr_faults = 0, reused = 0;
        for (int r = 0; r < N_ROUNDS; r++) {
            in = min2(in, inproc_measure(g, &ne_in));
            in_cpu = min2(in_cpu, inproc_cpu_ms);
            p1 = min2(p1, pool_measure(loop, pool, "one", 1, geo[g], &w, &ne1));
            p1_cpu = min2(p1_cpu, pool_cpu_ms);
            reused = pool_reused;
            if (pool_eval_cpu_ms < ev_cpu) {
                ev_cpu = pool_eval_cpu_ms;
                faults = pool_faults;
            }
            fr = min2(fr, pool_measure(loop, pool, "fresh", 1, geo[g], &w, &ne1));
            fr_cpu = min2(fr_cpu, pool_cpu_ms);
            if (pool_eval_cpu_ms < fr_ev_cpu) {
                fr_ev_cpu = pool_eval_cpu_ms;
                fr_faults = pool_faults;
            }
        }
        /* The fillet's target is relative, the small plate's absolute (its meshing is so short
         * that any fixed cost dominates a ratio). */
        int met = g == 0 ? p1 <= 1.10 * in : p1 - in <= 2.0;
        printf("%-30s %8zu %10.2f %10.2f %7.2fx %+10.2f %-26s %-7s %8.2f %8.2f %7.2fx %+8.2f "
               "%8.2f %7.1f\n", geometries[g], ne_in, in, p1, p1 / in, p1 - in,
               g == 0 ? "<= 1.10x in-process" : "<= +2 ms over in-process", met ? "met" : "missed",
               in_cpu, p1_cpu, p1_cpu / in_cpu, p1_cpu - in_cpu, ev_cpu, faults);
        printf("%-30s %8s %10s %10.2f %7.2fx %+10.2f %-26s %-7s %8s %8.2f %7.2fx %+8.2f "
               "%8.2f %7.1f\n", "  the same, fresh children", "", "", fr, fr / in, fr - in,
               "(--fresh-children)", "", "", fr_cpu, fr_cpu / in_cpu, fr_cpu - in_cpu, fr_ev_cpu,
               fr_faults);
        printf("  (%.0f %% of the default worker's evaluations were served by a child that had "
               "served one before; the default worker against fresh children: %.2fx by the wall "
               "clock, %.2fx in CPU)\n", 100 * reused, p1 / fr, p1_cpu / fr_cpu);
        double paced_cpu, paced = paced_measure(loop, pool, geo[g], &paced_cpu);
        printf("%-30s %8s %10s %10.2f %7.2fx %+10.2f %-26s %-7s %8s %8s %8s %8s %8.2f\n",
               "  the same, paced", "", "", paced, paced / in, paced - in, "(one at a time)",
               g == 0 ? (paced <= 1.10 * in ? "met" : "missed")
                      : (paced - in <= 2.0 ? "met" : "missed"), "", "", "", "", paced_cpu);
        if ((json_int_t)ne_in != ne1)
            printf("  (note: the worker's mesh has %lld elements, the in-process one %zu)\n",
                   (long long)ne1, ne_in);
        char name[96];
        snprintf(name, sizeof name, "evaluation, default worker / fresh children, %s (wall)",
                 g == 0 ? "fillet" : "plate");
        bench_result(name, NULL, BENCH_INFO, "%.2fx", p1 / fr);
        if (g == 0) {
            bench_result("evaluation through the worker / in-process, fillet (wall)",
                         "<= 1.10x", met ? BENCH_MET : BENCH_MISSED, "%.2fx", p1 / in);
            bench_result("evaluation through the worker / in-process, fillet (CPU)", "<= 1.10x",
                         p1_cpu <= 1.10 * in_cpu ? BENCH_MET : BENCH_MISSED, "%.2fx",
                         p1_cpu / in_cpu);
        } else {
            bench_result("evaluation through the worker - in-process, plate (wall)", "<= +2 ms",
                         met ? BENCH_MET : BENCH_MISSED, "%+.2f ms", p1 - in);
            bench_result("evaluation through the worker - in-process, plate (CPU)", "<= +2 ms",
                         p1_cpu - in_cpu <= 2.0 ? BENCH_MET : BENCH_MISSED, "%+.2f ms",
                         p1_cpu - in_cpu);
        }
    }
    printf("worker ms = a request's latency through 1 worker, requests back to back; ratio = "
           "worker / in-process, over ms = worker - in-process, by the wall clock (the verdict); "
           "the same in CPU ms (in cpu: this process; wk cpu: all the CPU of the worker, its "
           "geometry process and evaluation children per evaluation, from /proc, the parked "
           "child's prefault included), which other work on the machine skews less; eval cpu and "
           "faults: the evaluation's own CPU and page faults from its request to its answer (what "
           "the request waits for); paced: the median latency of requests sent one at a time "
           "%d ms apart (the parked child ready, not sharing the CPUs with the previous "
           "evaluation); the describe round trip above is the pool's own part\n", PACE_MS);
    getloadavg(load, 3);
    printf("load average now: %.2f\n", load[0]);
    printf("\nwhere the isolation's time goes: an evaluation in a child forked from this loaded "
           "process (no pool, pipes or JSON), ms per evaluation:\n");
    printf("%-30s %8s %10s %10s %12s %10s %10s %10s %10s %12s %10s\n", "geometry", "fork()",
           "child", "in-proc", "child faults", "exit+reap", "total", "child cpu", "in-proc cpu",
           "touched cpu", "2nd cpu");
    for (int g = 0; g < 2; g++) {
        struct fork_split best = {1e9, 1e9, 1e9, 0, 0, 0, 0}, fs;
        double total = 1e9, in = 1e9, in_cpu = 1e9;
        size_t ne;
        for (int r = 0; r < N_ROUNDS; r++) {
            in = min2(in, inproc_measure(g, &ne));
            in_cpu = min2(in_cpu, inproc_cpu_ms);
            double t = fork_measure(g, &fs);
            if (t < total) {
                total = t;
                best = fs;
            }
        }
        printf("%-30s %8.2f %10.2f %10.2f %12.0f %10.2f %10.2f %10.2f %10.2f %12.2f %10.2f\n",
               geometries[g], best.fork_ms, best.child_ms, in, best.minflt, best.exit_ms, total,
               best.child_cpu_ms, in_cpu, best.touched_cpu_ms, best.second_cpu_ms);
        char name[96];
        snprintf(name, sizeof name, "forked child's evaluation CPU / in-process, %s",
                 g == 0 ? "fillet" : "plate");
        bench_result(name, NULL, BENCH_INFO, "%.2fx (%.0f faults; %.2fx once every page was read "
                     "first; 2nd evaluation %.2fx)", best.child_cpu_ms / in_cpu, best.minflt,
                     best.touched_cpu_ms / in_cpu, best.second_cpu_ms / in_cpu);
    }
    printf("child faults = minor page faults in the child (copy-on-write and first touches); "
           "touched cpu = the evaluation's CPU in a child that first copied its heap and read "
           "one byte of every page it has mapped (not counted): what is left of the gap once no page is new to "
           "the child's address space; 2nd cpu = a second evaluation in the same child (what "
           "the default worker's reused children run at: a child serves several requests only "
           "of the settings measured to mesh there as in a fresh child)\n");
}

static void speedup_report(uv_loop_t *loop, struct pool *pool, char geo[][PATH_MAX],
                           const char *policy, double ceiling)
{
    double load[3] = {0, 0, 0};
    /* The ceiling is measured again in the same rounds as the pool runs: on a shared machine
     * it moves within minutes. Each figure is the best of its rounds (the least contended):
     * the speed-up min(pool-1) / min(pool-2) against 2 min(spin 1) / min(spin 2). */
    getloadavg(load, 3);
    printf("\n2 workers against 1, best of %d rounds, beside the machine's 2-process ceiling "
           "measured in the same rounds (load average %.2f), its loops under the workers' "
           "policy (%s, nice %d; as this process: \"normal ceiling\"); the 2 workers %s:\n"
           "%-30s %10s %10s %9s %9s %12s %10s %10s %15s\n", N_ROUNDS, load[0], policy,
           worker_nice, worker_spread ? "each on a CPU of its own" : "unpinned", "geometry",
           "pool-1 ms", "pool-2 ms", "speed-up", "ceiling", "of ceiling", "cpu/eval 1",
           "cpu/eval 2", "normal ceiling");
    for (int g = 0; g < 2; g++) {
        json_int_t ne;
        double p1 = 1e9, p2 = 1e9, s1 = 1e9, s2 = 1e9, w, c1 = 1e9, c2 = 1e9, n1 = 1e9, n2 = 1e9;
        for (int r = 0; r < N_ROUNDS; r++) {
            s1 = min2(s1, spin_ms(1, 1));
            s2 = min2(s2, spin_ms(2, 1));
            n1 = min2(n1, spin_ms(1, 0));
            n2 = min2(n2, spin_ms(2, 0));
            p1 = min2(p1, pool_measure(loop, pool, "one", 1, geo[g], &w, &ne));
            c1 = min2(c1, pool_cpu_ms);
            p2 = min2(p2, pool_measure(loop, pool, "two", 2, geo[g], &w, &ne));
            c2 = min2(c2, pool_cpu_ms);
        }
        double c = 2.0 * s1 / s2, of = (p1 / p2) / c;
        printf("%-30s %10.2f %10.2f %8.2fx %8.2fx %11.2fx %10.2f %10.2f %14.2fx\n",
               geometries[g], p1, p2, p1 / p2, c, of, c1, c2, 2.0 * n1 / n2);
        if (g == 0)
            bench_result("2 workers / 1, fillet, against the 2-process ceiling", ">= 0.95x",
                         of >= 0.95 ? BENCH_MET : BENCH_MISSED, "%.2fx (%.2fx, ceiling %.2fx)",
                         of, p1 / p2, c);
    }
    printf("pool-N ms = wall ms per evaluation with N workers busy (throughput); cpu/eval N = "
           "all the CPU per evaluation with N workers (parked children's prefault included); "
           "2-worker speed-up is bounded by the machine's ceiling (%.2fx at the start)\n",
           ceiling);
    printf("speed-up = throughput of 2 workers / 1 (target >= 0.95x the ceiling)\n");
}

/* The sandbox's cost: the same worker with --no-sandbox, warm and loading every request. */
static void sandbox_report(uv_loop_t *loop, struct pool *pool, char geo[][PATH_MAX])
{
    printf("\nsandbox (user, Landlock, seccomp) against the same worker with --no-sandbox, "
           "1 worker, best of %d rounds:\n", N_ROUNDS);
    printf("%-30s %12s %12s %8s\n", "evaluation", "sandbox ms", "no-sandbox", "ratio");
    for (int g = 0; g < 2; g++) {
        double with = 1e9, without = 1e9, w;
        json_int_t ne;
        for (int r = 0; r < N_ROUNDS; r++) {
            with = min2(with, pool_measure(loop, pool, "one", 1, geo[g], &w, &ne));
            without = min2(without, pool_measure(loop, pool, "open", 1, geo[g], &w, &ne));
        }
        printf("%-30s %12.2f %12.2f %7.3fx\n", geometries[g], with, without, with / without);
    }
    double cold = 1e9, cold_open = 1e9;
    for (int r = 0; r < N_ROUNDS; r++) {
        cold = min2(cold, cold_measure(loop, pool, "cold", geo));
        cold_open = min2(cold_open, cold_measure(loop, pool, "cold-open", geo));
    }
    printf("%-30s %12.2f %12.2f %7.3fx\n", "load + evaluation (both, cold)", cold, cold_open,
           cold / cold_open);
}

int main(int argc, char **argv)
{
    enum { PART_ALL, PART_OVERHEAD, PART_SPEEDUP } part = PART_ALL;
    const char *build = getenv("BUILD"), *policy = "the default of a daemon leading its session";
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--overhead")) {
            part = PART_OVERHEAD;
        } else if (!strcmp(argv[i], "--speedup")) {
            part = PART_SPEEDUP;
        } else if (!strcmp(argv[i], "--worker-policy") && i + 1 < argc &&
                   daemon_config_worker_policy(argv[i + 1]) >= 0) {
            policy = argv[++i];
            worker_policy = daemon_config_worker_policy(policy);
        } else if (!strcmp(argv[i], "--worker-nice") && i + 1 < argc &&
                   strspn(argv[i + 1], "0123456789") == strlen(argv[i + 1]) &&
                   argv[i + 1][0] && strlen(argv[i + 1]) <= 2 && atoi(argv[i + 1]) <= 19) {
            worker_nice = atoi(argv[++i]);
        } else if (!strcmp(argv[i], "--worker-affinity") && i + 1 < argc &&
                   daemon_config_worker_affinity(argv[i + 1]) >= 0) {
            worker_affinity = daemon_config_worker_affinity(argv[++i]);
        } else {
            fprintf(stderr, "usage: bench_pool [--overhead|--speedup] "
                            "[--worker-policy idle|batch|normal] [--worker-nice N]\n"
                            "       [--worker-affinity spread|none]\n  (the "
                            "workers' scheduling, as the daemon's options; by default those of "
                            "a daemon leading its session)\n");
            return 2;
        }
    }
    struct daemon_config given = {.worker_batch = worker_policy,
                                  .worker_affinity = worker_affinity};
    int own_sessions;
    daemon_config_workers(&given, 1, 0, &worker_policy, &worker_spread, &own_sessions);
    char rel[PATH_MAX], worker[PATH_MAX], geo[2][PATH_MAX];
    snprintf(rel, sizeof rel, "%s/meshtune-worker-gmsh", build && *build ? build : "build");
    if (!realpath(rel, worker)) {
        fprintf(stderr, "bench_pool: %s: build the workers first (make)\n", rel);
        return 1;
    }
    for (int g = 0; g < 2; g++)
        if (!realpath(geometries[g], geo[g])) {
            fprintf(stderr, "bench_pool: %s: run from the repository root\n", geometries[g]);
            return 1;
        }

    inproc_init();
    for (int g = 0; g < 2; g++)
        inproc_load(geo[g], g);

    /* One pool, two adapters over the same worker binary: "one" with 1 worker, "two" with 2.
     * Idle workers cost nothing, so both stay up for the whole run. */
    uv_loop_t loop;
    struct pool pool;
    uv_loop_init(&loop);
    pool_init(&pool, &loop, NULL);
    add_adapter(&pool, "one", worker, 1);
    add_adapter(&pool, "two", worker, 2);
    /* Every evaluation in a fresh child: what the default worker's reused children save. */
    char *fresh_args[] = {"--fresh-children"};
    add_adapter_args(&pool, "fresh", worker, 1, fresh_args, 1);
    struct batch b;
    /* The sandbox's cost: the same worker binary without it, warm and with every request
     * loading its geometry (--cache 1, two geometries in turn). */
    char *open_args[] = {"--no-sandbox"}, *cold_args[] = {"--cache", "1"};
    char *cold_open_args[] = {"--cache", "1", "--no-sandbox"};
    add_adapter_args(&pool, "open", worker, 1, open_args, 1);
    add_adapter_args(&pool, "cold", worker, 1, cold_args, 2);
    add_adapter_args(&pool, "cold-open", worker, 1, cold_open_args, 3);
    for (int g = 0; g < 2; g++) { /* every worker loads both geometries before timing */
        run_batch(&loop, &pool, "one", geo[g], N_WARMUP, &b);
        run_batch(&loop, &pool, "two", geo[g], 2 * N_WARMUP, &b);
        run_batch(&loop, &pool, "open", geo[g], N_WARMUP, &b);
        run_batch(&loop, &pool, "fresh", geo[g], N_WARMUP, &b);
    }

    double load[3] = {0, 0, 0};
    getloadavg(load, 3);
    printf("load average before: %.2f on %u cores (other work on the machine skews every "
           "number; each is the best of %d rounds)\n", load[0], uv_available_parallelism(),
           N_ROUNDS);
    double ceiling = machine_ceiling();
    printf("machine ceiling now: a CPU-bound loop in 2 processes runs %.2fx the throughput of 1\n",
           ceiling);
    if (part != PART_SPEEDUP)
        overhead_report(&loop, &pool, geo, policy);
    if (part != PART_OVERHEAD)
        speedup_report(&loop, &pool, geo, policy, ceiling);
    if (part == PART_ALL)
        sandbox_report(&loop, &pool, geo);
    pool_close(&pool, on_closed);
    uv_run(&loop, UV_RUN_DEFAULT);
    uv_loop_close(&loop);
    for (int g = 0; g < 2; g++)
        adapter_ops.unload(handles[g]);
    json_decref(params);
    space_free(&space);
    return 0;
}
