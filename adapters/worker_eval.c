/* worker_eval.c: one evaluation — in the child forked for it (mesh, measure, score, write the
 * mesh, answer) and as the worker sees it (send it to the geometry's process, enforce the
 * timeout, turn a crash, a limit or a kill into a failed answer with its cause).
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <jansson.h>

#include "../mesh/metric.h"
#include "../mesh/metric_json.h"
#include "../mesh/msh.h"
#include "../mesh/metric_volume.h"
#include "../mesh/regions.h"
#include "../mesh/sweep_json.h"
#include "../util/sha256.h"
#include "../util/io.h"
#include "../util/signame.h"
#include "../util/utf8.h"
#include "adapter.h"
#include "sandbox.h"
#include "worker_int.h"

/* Signals a process raises itself when its own code fails; any other signal the worker did not
 * send came from outside (an operator, the OOM killer) and says nothing about the parameters. */
int worker_signal_is_crash(int sig)
{
    return sig == SIGSEGV || sig == SIGABRT || sig == SIGBUS || sig == SIGFPE ||
           sig == SIGILL || sig == SIGTRAP || sig == SIGXCPU;
}

int64_t rusage_cpu_us(const struct rusage *ru)
{
    return (int64_t)(ru->ru_utime.tv_sec + ru->ru_stime.tv_sec) * 1000000 + ru->ru_utime.tv_usec +
           ru->ru_stime.tv_usec;
}

/* Virtual size and resident size from an open statm file, or of process `pid` (0: this one),
 * in bytes. */
void worker_memory_of_fd(int fd, uint64_t *vm, uint64_t *rss)
{
    char buf[128];
    unsigned long pages = 0, resident = 0;
    ssize_t n = fd >= 0 ? pread(fd, buf, sizeof buf - 1, 0) : -1;
    if (n > 0) {
        buf[n] = '\0';
        if (sscanf(buf, "%lu %lu", &pages, &resident) != 2)
            pages = resident = 0;
    }
    *vm = (uint64_t)pages * (uint64_t)sysconf(_SC_PAGESIZE);
    *rss = (uint64_t)resident * (uint64_t)sysconf(_SC_PAGESIZE);
}

void worker_memory_of(pid_t pid, uint64_t *vm, uint64_t *rss)
{
    char path[64];
    if (pid)
        snprintf(path, sizeof path, "/proc/%d/statm", (int)pid);
    else
        snprintf(path, sizeof path, "/proc/self/statm");
    int fd = open(path, O_RDONLY | O_CLOEXEC);
    worker_memory_of_fd(fd, vm, rss);
    if (fd >= 0)
        close(fd);
}
/* Hex SHA-256 of the mesh as scored (adapters/PROTOCOL.md, "Mesh identity"): per surface
 * element its Gmsh type, node count and node indices renumbered by first use, then the
 * coordinates of the used nodes in that order. Tags, entities and unused nodes do not count,
 * so two parameter sets that produce the same mesh have the same hash. Returns 0 or -1. */
static int mesh_identity(const struct mesh *m, char hex[65])
{
    uint32_t *order = malloc((m->nnodes ? m->nnodes : 1) * sizeof *order);
    uint32_t *renum = malloc((m->nnodes ? m->nnodes : 1) * sizeof *renum);
    if (!order || !renum) {
        free(order);
        free(renum);
        return -1;
    }
    memset(renum, 0xff, (m->nnodes ? m->nnodes : 1) * sizeof *renum);
    struct sha256 h;
    sha256_init(&h);
    uint32_t used = 0;
    for (size_t e = 0; e < m->nelems; e++) {
        const struct mesh_elem *el = &m->elems[e];
        uint8_t head[8] = {el->gmsh_type, 0, 0, 0, el->nnodes, 0, 0, 0};
        sha256_update(&h, head, sizeof head);
        for (unsigned k = 0; k < el->nnodes; k++) {
            uint32_t n = el->node[k];
            if (renum[n] == UINT32_MAX) {
                renum[n] = used;
                order[used++] = n;
            }
            uint8_t le[4] = {(uint8_t)renum[n], (uint8_t)(renum[n] >> 8),
                             (uint8_t)(renum[n] >> 16), (uint8_t)(renum[n] >> 24)};
            sha256_update(&h, le, sizeof le);
        }
    }
    for (uint32_t i = 0; i < used; i++) {
        const double *xyz = mesh_node_xyz(m, order[i]);
        for (int c = 0; c < 3; c++) {
            uint64_t bits;
            memcpy(&bits, &xyz[c], sizeof bits);
            uint8_t le[8];
            for (int b = 0; b < 8; b++)
                le[b] = (uint8_t)(bits >> (8 * b));
            sha256_update(&h, le, sizeof le);
        }
    }
    uint8_t digest[32];
    sha256_final(&h, digest);
    sha256_digest_hex(digest, hex);
    free(order);
    free(renum);
    return 0;
}

/* A failure the sandbox explains: the script tried something it may not, and the mesher went on
 * (or failed) after the call failed. Named, and the geometry's fault. */
json_t *worker_refused_answer(const char *what)
{
    char reason[256];
    snprintf(reason, sizeof reason, "the sandbox refused %s: the geometry tried to %s", what,
             !strcmp(what, "execve") || !strcmp(what, "execveat") ? "run a program"
             : !strcmp(what, "socket")                           ? "open a network socket"
             : !strcmp(what, "clone") || !strcmp(what, "fork") || !strcmp(what, "vfork")
                 ? "start a process"
                 : "leave the sandbox");
    return worker_failed_cause(NULL, CAUSE_GEOMETRY, reason);
}

/* The evaluation children's no-new-processes filter, built once in the geometry's process
 * before its load: building it with libseccomp in every child cost about 1 ms of CPU per
 * evaluation (bench_pool), installing the built program costs one system call. */
static struct sandbox_filter eval_filter;
static int eval_filter_rc;
static char eval_filter_err[256];

void evaluation_filter_prepare(void)
{
    if (!adapter_ops.program)
        eval_filter_rc = sandbox_filter_prepare(&eval_filter, eval_filter_err,
                                                sizeof eval_filter_err);
}

/* In the evaluation child before its request: its own process group (at a timeout the worker
 * kills the evaluation with everything it started, the exec adapter's mesher), and no new
 * processes, except for the exec adapter, whose mesher is one (it confines the mesher itself
 * just before starting it). Returns 0, or -1 with a message. */
int evaluation_prepare(char *err, size_t errlen)
{
    setpgid(0, 0);
    if (adapter_ops.program)
        return 0;
    if (eval_filter_rc != 0) {
        snprintf(err, errlen, "%s", eval_filter_err);
        return -1;
    }
    if (sandbox_filter_install(&eval_filter) != 0) {
        snprintf(err, errlen, "sandbox: cannot install the seccomp filter: %s", strerror(errno));
        return -1;
    }
    return 0;
}

/* Whether this child may serve another request of its class after the one it answers now
 * (worker_zygote.c, "a child that serves several requests"): only after a success the sandbox
 * had nothing to say about, while it has served fewer than EVAL_REUSE_MAX and its peak memory
 * stays near the geometry's own: a later request must not fail, or be judged near the memory
 * limit, for what an earlier one left (an eighth of the limit, 256 MiB without one). */
static int reuse_offer(const json_t *answer, int flags, unsigned served, uint64_t limit)
{
    struct rusage ru;
    uint64_t vm, rss;
    if (!(flags & EVAL_REUSE) || (flags & EVAL_LEARN) || !adapter_ops.reuse_reset ||
        served + 1 >= EVAL_REUSE_MAX || sandbox_refused() ||
        strcmp(json_string_value(json_object_get(answer, "status")) ?: "", "ok") != 0 ||
        getrusage(RUSAGE_SELF, &ru) != 0)
        return 0;
    worker_memory_of_fd(zygote_statm, &vm, &rss);
    uint64_t peak = (uint64_t)ru.ru_maxrss * 1024, room = limit ? limit / 8 : 256u << 20;
    return peak <= rss + room;
}

/* ---- an evaluation child that runs out of memory under its limit ----
 *
 * A mesher that cannot allocate under the child's RLIMIT_AS mostly dies of it: Gmsh and
 * OpenCASCADE let std::bad_alloc end in abort(), C code dereferences the NULL that malloc gave
 * it. The peak resident memory the worker sees afterwards (evaluation_run) misses an
 * allocation refused whole, which touched nothing, and a crash says nothing of why. So the
 * child tells: a failed operator new is recorded by a new-handler, and a crash (SIGABRT,
 * SIGSEGV, SIGBUS) after one, or while less than an eighth of the limit is left, is answered
 * from the signal handler as out of memory, naming the limit. The answer is built before the
 * mesher runs: a signal handler must not allocate. */
static volatile sig_atomic_t oom_seen, oom_armed;
static struct {
    int answer_fd, fd, flags;
    uint32_t seq;
    uint64_t limit;
    size_t len;
    char answer[512];
} oom;

/* std::set_new_handler, by its mangled name (this file is C): the C++ runtime is loaded
 * whenever a C++ mesher is (Gmsh, Netgen); weak, so that a worker without it still links and
 * only lacks the handler. */
typedef void new_handler_fn(void);
extern new_handler_fn *_ZSt15set_new_handlerPFvvE(new_handler_fn *h) __attribute__((weak));

static void on_new_failed(void)
{
    oom_seen = 1;
    /* Uninstalled, operator new throws std::bad_alloc as it would without a handler; one that
     * returned would be called again for the same allocation, forever. */
    _ZSt15set_new_handlerPFvvE(NULL);
}

/* Whether the process is within an eighth of its RLIMIT_AS: the limit counts every mapping,
 * even one never touched, so a refused PROT_NONE mapping of that size says so. */
static int address_space_short(void)
{
    size_t probe = (size_t)(oom.limit / 8);
    void *p = mmap(NULL, probe, PROT_NONE, MAP_PRIVATE | MAP_ANONYMOUS | MAP_NORESERVE, -1, 0);
    if (p == MAP_FAILED)
        return errno == ENOMEM;
    munmap(p, probe);
    return 0;
}

/* The answer of evaluation_child's `send:`, written with system calls only. */
static void on_crash(int sig)
{
    int saved = errno;
    if (oom_armed && (oom_seen || address_space_short())) {
        struct eval_frame f;
        struct rusage self;
        memset(&f, 0, sizeof f);
        memset(&self, 0, sizeof self);
        getrusage(RUSAGE_SELF, &self);
        f.len = (uint32_t)oom.len;
        f.maxrss_kb = self.ru_maxrss;
        f.cpu_us = rusage_cpu_us(&self);
        f.seq = oom.seq;
        if (io_write_all(oom.answer_fd, &f, sizeof f) == 0 &&
            io_write_all(oom.answer_fd, oom.answer, oom.len) == 0) {
            f.len = 0;
            if (io_write_all(oom.fd, &f, sizeof f) == 0)
                while (oom.flags & EVAL_AWAIT_END)
                    pause();
            _exit(0);
        }
    }
    errno = saved;
    raise(sig); /* SA_RESETHAND: the default action, once the handler returns */
}

/* "2 GiB", "300 MiB". */
static void limit_name(uint64_t limit, char *out, size_t outlen)
{
    if (limit >= (1u << 30) && limit % (1u << 30) == 0)
        snprintf(out, outlen, "%" PRIu64 " GiB", limit >> 30);
    else
        snprintf(out, outlen, "%" PRIu64 " MiB", limit >> 20);
}

/* The reason an evaluation that ran out of memory under `limit` fails with. */
static void oom_reason(uint64_t limit, char *out, size_t outlen)
{
    char name[32];
    limit_name(limit, name, sizeof name);
    snprintf(out, outlen, "memory limit exceeded (%" PRIu64 " MiB): out of memory: the mesher "
             "could not allocate within the worker's memory limit of %s (the adapter's "
             "memory_limit)",
             limit >> 20, name);
}

/* Before the mesher runs, with the limit set: the new-handler, the crash handlers on a stack
 * of their own (a crash may be a stack overflow), and the answer they would send. */
static void oom_arm(uint64_t limit, int answer_fd, int fd, uint32_t seq, int flags)
{
    static char stack[1 << 16];
    static int installed;
    char reason[300];
    json_t *a;
    char *line;

    oom_seen = 0;
    oom_armed = 0;
    oom_reason(limit, reason, sizeof reason);
    a = worker_failed_cause(NULL, CAUSE_PARAMETERS, reason);
    line = a ? json_dumps(a, JSON_COMPACT) : NULL;
    json_decref(a);
    if (!line || strlen(line) >= sizeof oom.answer) {
        free(line);
        return;
    }
    oom.len = strlen(line);
    memcpy(oom.answer, line, oom.len);
    free(line);
    oom.answer_fd = answer_fd;
    oom.fd = fd;
    oom.seq = seq;
    oom.flags = flags;
    oom.limit = limit;
    if (_ZSt15set_new_handlerPFvvE)
        _ZSt15set_new_handlerPFvvE(on_new_failed);
    if (!installed) {
        stack_t ss = {.ss_sp = stack, .ss_size = sizeof stack};
        struct sigaction sa;
        memset(&sa, 0, sizeof sa);
        sa.sa_handler = on_crash;
        sa.sa_flags = SA_ONSTACK | SA_RESETHAND;
        sigemptyset(&sa.sa_mask);
        installed = sigaltstack(&ss, NULL) == 0 && sigaction(SIGABRT, &sa, NULL) == 0 &&
                    sigaction(SIGSEGV, &sa, NULL) == 0 && sigaction(SIGBUS, &sa, NULL) == 0;
    }
    oom_armed = installed;
}

/* Runs in the evaluation child: decode the request blob, mesh, measure, score, write the mesh
 * file; the answer goes to `fd` as one struct eval_frame and its bytes (then, with EVAL_LEARN,
 * the pages it touched; or, offering to serve another request, its ready byte). */
int evaluation_child(void *handle, const char *blob, size_t len, int fd, int answer_fd,
                     uint32_t seq, const char *prepare_err, int flags, unsigned served)
{
    char err[1024] = "";
    struct mesh m;
    struct metric_stats st;
    struct metric_score sc;
    struct metric_settings settings;
    json_t *a = NULL, *req = NULL;
    json_error_t je;
    json_int_t limit = 0;
    struct rusage ru0; /* the evaluation starts with its request */
    getrusage(RUSAGE_SELF, &ru0);
    mesh_init(&m);
    metric_settings_default(&settings);

    if (prepare_err) {
        a = worker_failed_cause(NULL, CAUSE_ENVIRONMENT, prepare_err);
        goto send;
    }
    req = json_loadb(blob, len, 0, &je);
    json_t *params = json_object_get(req, "params");
    const char *output = json_string_value(json_object_get(req, "output"));
    int binary = json_is_true(json_object_get(req, "binary"));
    limit = json_integer_value(json_object_get(req, "memory_limit"));
    if (limit > 0) {
        /* The limit counts what the evaluation adds to the loaded geometry's process. (A
         * child serving another request of its class sets the same limit again.) */
        uint64_t vm, rss;
        worker_memory_of_fd(zygote_statm, &vm, &rss);
        struct rlimit rl = {vm + (uint64_t)limit, vm + (uint64_t)limit};
        setrlimit(RLIMIT_AS, &rl);
        oom_arm((uint64_t)limit, answer_fd, fd, seq, flags);
    }
    if (!req || metric_settings_from_json(json_object_get(req, "metric"), &settings, err,
                                          sizeof err) != 0) {
        a = worker_failed_cause(NULL, CAUSE_ENVIRONMENT, "internal: bad evaluation blob");
        goto send;
    }
    double t0 = worker_now_ms();
    json_t *area = json_object_get(req, "area");
    if (area && (!adapter_ops.restrict_area ||
                 adapter_ops.restrict_area(handle, area, params, err, sizeof err) != 0)) {
        a = worker_failed(NULL, adapter_ops.restrict_area ? err : "area: this adapter meshes "
                          "whole models only");
        goto send;
    }
    int mrc = adapter_ops.mesh(handle, params, &m, err, sizeof err);
    if (mrc != 0) {
        a = worker_failed_cause(NULL, mrc == ADAPTER_EREFUSED ? CAUSE_GEOMETRY : CAUSE_PARAMETERS,
                         err[0] ? err : "the mesher failed without a message");
        goto send;
    }
    double t1 = worker_now_ms();
    int rc = metric_measure(&m, settings.max_edge, &st);
    if (rc == MESH_EINVAL) {
        a = worker_failed(NULL, "the mesh has no surface elements");
        goto send;
    } else if (rc != 0) {
        a = worker_failed(NULL, "out of memory while scoring the mesh");
        goto send;
    }
    /* Regional metrics (mesh/regions.h) need the mesh's physical groups, which the adapter
     * converted with it; a region naming a group the geometry lacks fails the evaluation with
     * a message naming the field. */
    if (settings.nregions) {
        rc = regions_measure(&m, settings.regions, settings.nregions, st.regions, err,
                             sizeof err);
        if (rc != 0) {
            a = worker_failed(NULL, err);
            goto send;
        }
        st.nregions = settings.nregions;
    }
    /* A sweep job that scores the volume: the section swept and measured too (mesh/sweep.h);
     * the score then takes the volume's terms. A sweep the section refuses fails it. */
    if (json_object_get(req, "sweep")) {
        struct mesh vol;
        if (sweep_spec_from_json(json_object_get(req, "sweep"), &settings.sweep) != 0 ||
            sweep_mesh(&m, &settings.sweep, &vol, err, sizeof err) != 0) {
            char reason[1100];
            snprintf(reason, sizeof reason, "sweep: %s", err[0] ? err : "malformed");
            a = worker_failed(NULL, reason);
            goto send;
        }
        rc = metric_volume_measure(&vol, settings.max_edge, &st.volume);
        mesh_free(&vol);
        if (rc != 0) {
            a = worker_failed(NULL, "out of memory while scoring the swept volume");
            goto send;
        }
        st.has_volume = settings.score_volume = 1;
    }
    metric_score(&st, &settings, &sc);
    char identity[65];
    if (mesh_identity(&m, identity) != 0) {
        a = worker_failed(NULL, "out of memory while hashing the mesh");
        goto send;
    }
    double t2 = worker_now_ms();
    /* output.if_below (adapters/PROTOCOL.md): a mesh scoring at or above it is not written,
     * which a caller that keeps only a new best would remove unread. The margin writes a mesh
     * a rounding away from the bound rather than miss one. */
    json_t *below = json_object_get(req, "write_below");
    int write = output && (!json_is_number(below) ||
                           sc.total < json_number_value(below) +
                                          1e-12 * (1 + fabs(json_number_value(below))));
    if (write && msh_write_file(output, &m, binary, err, sizeof err) != 0) {
        /* A full disk or a failing one is the machine's state, not the parameters'. */
        int e = errno;
        char reason[1200];
        snprintf(reason, sizeof reason, "cannot write the mesh: %s", err);
        a = worker_failed_cause(NULL, e == ENOSPC || e == EIO || e == EDQUOT || e == EROFS
                                   ? CAUSE_ENVIRONMENT : CAUSE_PARAMETERS, reason);
        goto send;
    }
    /* With the exec adapter's mesher, which this process waited for (a new child has no
     * children's time before its request). */
    struct rusage ru1, kids;
    getrusage(RUSAGE_SELF, &ru1);
    getrusage(RUSAGE_CHILDREN, &kids);
    a = json_pack("{s:s, s:o, s:o, s:O, s:f, s:f, s:s, s:f, s:I, s:I}", "status", "ok", "stats",
                  metric_stats_to_json(&st), "score", metric_report_to_json(&st, &sc),
                  "params", params, "mesh_ms", t1 - t0, "score_ms", t2 - t1, "mesh_sha256",
                  identity, "cpu_ms",
                  (double)(rusage_cpu_us(&ru1) - rusage_cpu_us(&ru0) + rusage_cpu_us(&kids)) / 1e3,
                  "page_faults", (json_int_t)(ru1.ru_minflt - ru0.ru_minflt + ru1.ru_majflt -
                                              ru0.ru_majflt + kids.ru_minflt + kids.ru_majflt),
                  "reused", (json_int_t)served);
    if (a && output && !write)
        json_object_set_new(a, "mesh_written", json_false());
send:
    /* From here on a crash is no longer the mesher's: the answer is on its way. */
    oom_armed = 0;
    if (oom_seen && a && strcmp(json_string_value(json_object_get(a, "status")) ?: "", "ok")) {
        /* The mesher caught std::bad_alloc and failed with a message of its own. */
        char reason[300];
        oom_reason((uint64_t)limit, reason, sizeof reason);
        json_decref(a);
        a = worker_failed_cause(NULL, CAUSE_PARAMETERS, reason);
    }
    if (sandbox_refused()) {
        /* Whatever the mesher made of the failed call, the geometry asked for it. */
        json_decref(a);
        a = worker_refused_answer(sandbox_refused());
    }
    char *s = a ? json_dumps(a, JSON_COMPACT | JSON_REAL_PRECISION(17)) : NULL;
    int offer = s && reuse_offer(a, flags, served, limit > 0 ? (uint64_t)limit : 0);
    mesh_free(&m);
    json_decref(a);
    json_decref(req);
    if (s) {
        /* The frame says the answer is whole: what this process does after it (its exit) is
         * no part of the answer. */
        struct eval_frame f;
        struct rusage self, kids;
        memset(&f, 0, sizeof f);
        memset(&self, 0, sizeof self);
        memset(&kids, 0, sizeof kids);
        getrusage(RUSAGE_SELF, &self);
        getrusage(RUSAGE_CHILDREN, &kids);
        size_t n = strlen(s);
        f.len = (uint32_t)n;
        f.maxrss_kb = self.ru_maxrss > kids.ru_maxrss ? self.ru_maxrss : kids.ru_maxrss;
        f.cpu_us = rusage_cpu_us(&self) + rusage_cpu_us(&kids);
        f.reusable = (uint32_t)offer;
        f.seq = seq;
        /* The answer straight to the worker, the frame and its bytes in one write; then the
         * note to the zygote. */
        char *framed = malloc(sizeof f + n);
        int sent = 0;
        if (framed) {
            memcpy(framed, &f, sizeof f);
            memcpy(framed + sizeof f, s, n);
            sent = io_write_all(answer_fd, framed, sizeof f + n) == 0;
            free(framed);
        }
        f.len = 0;
        sent = sent && io_write_all(fd, &f, sizeof f) == 0;
        free(s);
        if (sent && offer) {
            /* Off the answer's path: the model and options back as the load left them, then
             * the ready byte the zygote waits for before it hands this child a request. */
            uint8_t ready = adapter_ops.reuse_reset(handle) == 0 && !sandbox_refused();
            if (io_write_all(fd, &ready, 1) == 0 && ready)
                return 1;
        }
        if (sent) {
            if (flags & EVAL_LEARN)
                prefault_learn_report(fd); /* after the answer: no part of the request's time */
            /* Answered: the zygote ends this process (or its parent-death signal does), so
             * that it never ends on its own after the zygote that should reap it is gone. */
            while (flags & EVAL_AWAIT_END)
                pause();
        }
        _exit(0);
    }
    /* _exit: no atexit handlers, no stdio flush, no Gmsh or OpenCASCADE teardown. */
    _exit(3);
}

int worker_fresh_children;

/* The request's reuse class (struct zygote_request): 0 unless the adapter declares its
 * parameters reusable; never for one area of a model, which the child cuts the model down to.
 * The memory limit is the one thing besides the request a child keeps from the first
 * evaluation it serves (its RLIMIT_AS), so it is the class. */
static uint64_t evaluation_reuse_class(const struct worker_geometry *g, const json_t *blob,
                                       uint64_t memory_limit)
{
    if (worker_fresh_children || !adapter_ops.reusable || !adapter_ops.reuse_reset ||
        adapter_ops.program || json_object_get(blob, "area") ||
        !adapter_ops.reusable(json_object_get(blob, "params"), g->reuse_facts))
        return 0;
    return memory_limit + 1;
}

/* Reads the zygote's next report about request `seq`, skipping stale ones (an earlier child
 * that answered and died before it told the zygote so). Returns 0, or -1 when the zygote is
 * gone. */
static int zygote_next_report(struct worker_geometry *g, uint32_t seq, struct zygote_report *rep,
                              double deadline)
{
    do {
        if (worker_read_until(g->status_fd, rep, sizeof *rep, deadline) != 0)
            return -1;
    } while (rep->seq != seq);
    return 0;
}

/* An answer frame (struct eval_frame) as it arrives on the non-blocking answer pipe. */
struct answer_in {
    struct eval_frame f;
    size_t have;   /* bytes of the frame and its answer read so far */
    char *buf;     /* the answer, once its length is known (NULL when it is too long) */
    int whole, truncated;
};

/* Reads what the answer pipe holds. Returns 1 once a whole frame of request `seq` is in, 0 when
 * more is to come, -1 when the pipe is closed (the zygote and its children are gone). */
static int answer_read(int fd, uint32_t seq, struct answer_in *in)
{
    char scratch[65536];
    while (!in->whole) {
        char *dst;
        size_t want;
        if (in->have < sizeof in->f) {
            dst = (char *)&in->f + in->have;
            want = sizeof in->f - in->have;
        } else {
            size_t at = in->have - sizeof in->f;
            if (at == 0 && !in->buf && !in->truncated) {
                in->truncated = in->f.len > WORKER_MAX_ANSWER;
                if (!in->truncated && !(in->buf = malloc((size_t)in->f.len + 1)))
                    return -1;
            }
            want = in->f.len - at;
            dst = in->truncated ? scratch : in->buf + at;
            if (in->truncated && want > sizeof scratch)
                want = sizeof scratch;
        }
        ssize_t k = want ? read(fd, dst, want) : 0;
        if (want && k < 0 && errno == EINTR)
            continue;
        if (want && k < 0 && (errno == EAGAIN || errno == EWOULDBLOCK))
            return 0;
        if (want && k <= 0)
            return -1;
        in->have += (size_t)k;
        if (in->have >= sizeof in->f && in->have - sizeof in->f == in->f.len &&
            (in->buf || in->truncated)) {
            if (in->f.seq == seq) {
                in->whole = 1;
            } else { /* not this request's: dropped (answer_drain keeps this from happening) */
                free(in->buf);
                memset(in, 0, sizeof *in);
            }
        }
    }
    return 1;
}

/* After the child ended (the zygote reaped it), everything it wrote is in the pipe: a whole
 * frame counts, the rest of a cut one is dropped, so the next request starts on a clean pipe. */
static void answer_drain(struct worker_geometry *g, uint32_t seq, struct answer_in *in)
{
    if (answer_read(g->answer_fd, seq, in) == 1)
        return;
    char scratch[4096];
    while (read(g->answer_fd, scratch, sizeof scratch) > 0)
        ;
}

/* Waits for the child's answer, or for the zygote's word that it ended without one, until
 * the deadline (0: none). Returns 0 (*ended / *timed_out say which when there is no whole
 * answer), or -1 when the zygote is gone. */
static int answer_wait(struct worker_geometry *g, uint32_t seq, double deadline,
                       struct answer_in *in, struct zygote_report *rep, int *ended,
                       int *timed_out)
{
    for (;;) {
        int left = -1;
        if (deadline > 0) {
            double d = deadline - worker_now_ms();
            if (d <= 0) {
                *timed_out = 1;
                return 0;
            }
            left = (int)ceil(d);
        }
        struct pollfd p[2] = {{.fd = g->answer_fd, .events = POLLIN},
                              {.fd = g->status_fd, .events = POLLIN}};
        int n = poll(p, 2, left);
        if (n < 0 && errno == EINTR)
            continue;
        if (n < 0)
            return -1;
        if (n == 0)
            continue; /* the deadline check above ends it */
        if (p[0].revents) {
            int r = answer_read(g->answer_fd, seq, in);
            if (r == 1)
                return 0;
            if (r < 0)
                return -1;
        }
        if (p[1].revents) {
            if (io_read_exact(g->status_fd, rep, sizeof *rep) != 0)
                return -1;
            if (rep->seq == seq) {
                *ended = 1;
                return 0;
            }
        }
    }
}

/* Sends one evaluation to the geometry's zygote and waits for the answer within the timeout.
 * Returns the answer (new reference): the child's own, or a failed one saying why there is
 * none. Sets *zygote_lost when the geometry's process died and must be started again. */
json_t *evaluation_run(struct worker_geometry *g, json_t *blob_json, unsigned timeout_ms,
                       uint64_t memory_limit, int *zygote_lost)
{
    char reason[512];
    *zygote_lost = 0;
    char *blob = json_dumps(blob_json, JSON_COMPACT | JSON_REAL_PRECISION(17));
    if (!blob)
        return worker_failed_cause(NULL, CAUSE_ENVIRONMENT, "worker out of memory");
    struct zygote_request head = {.len = (uint32_t)strlen(blob), .seq = ++g->seq,
                                  .reuse = evaluation_reuse_class(g, blob_json, memory_limit)};
    uint64_t base_vm, base_rss;
    worker_memory_of(g->zygote, &base_vm, &base_rss);
    int bad = head.len > ZYGOTE_MAX_REQUEST || io_write_all(g->cmd_fd, &head, sizeof head) ||
              io_write_all(g->cmd_fd, blob, head.len);
    free(blob);
    struct zygote_report rep;
    if (bad || zygote_next_report(g, head.seq, &rep, 0) != 0 || rep.kind != ZYGOTE_STARTED) {
        *zygote_lost = 1;
        return worker_failed_cause(NULL, CAUSE_ENVIRONMENT,
                            "the geometry's process died; it will be loaded again");
    }
    int32_t pid = rep.pid;
    if (pid == ZYGOTE_THREADED)
        return worker_failed_cause(NULL, CAUSE_ENVIRONMENT, "the geometry's process has "
                                   "threads (a mesher library started them): it does not fork "
                                   "evaluations");
    if (pid < 0)
        return worker_failed_cause(NULL, CAUSE_ENVIRONMENT, "worker cannot fork the evaluation");

    double t0 = worker_now_ms();
    double deadline = timeout_ms ? t0 + timeout_ms : 0;
    struct answer_in in = {0};
    int ended = 0, timed_out = 0;
    memset(&rep, 0, sizeof rep);
    /* The child's answer comes straight on the answer pipe; the zygote's status pipe speaks
     * only when the child ended without one (or, for the exec adapter, after every answer). */
    int lost = answer_wait(g, head.seq, deadline, &in, &rep, &ended, &timed_out);
    if (!lost && timed_out) {
        kill(-pid, SIGKILL);
        kill(pid, SIGKILL);
        /* Its end, or an answer that came whole at the last moment (then the zygote has
         * nothing to report): either way the evaluation timed out. */
        int again = 0;
        lost = answer_wait(g, head.seq, 0, &in, &rep, &ended, &again) != 0;
        if (!ended)
            rep.cpu_us = in.f.cpu_us;
    }
    if (!lost && ended)
        answer_drain(g, head.seq, &in); /* the child is reaped: all it wrote is in the pipe */
    else if (!lost && adapter_ops.program)
        lost = zygote_next_report(g, head.seq, &rep, 0) != 0; /* its mesher's time */
    double wall_ms = worker_now_ms() - t0;
    if (lost || (ended && rep.kind != ZYGOTE_ENDED)) {
        free(in.buf);
        *zygote_lost = 1;
        return worker_failed_cause(NULL, CAUSE_ENVIRONMENT,
                            "the geometry's process died; it will be loaded again");
    }
    int whole = in.whole && !timed_out;
    if (whole && !adapter_ops.program) {
        rep.maxrss_kb = in.f.maxrss_kb;
        rep.wait_status = 0;
    } else if (whole) {
        rep.wait_status = 0; /* answered; how its process ended is not the answer's */
    }
    char *buf = whole ? in.buf : NULL;
    uint32_t len = whole && !in.truncated ? in.f.len : 0;
    if (!buf) {
        free(in.buf);
        in.buf = NULL;
    }

    /* Peak resident memory is the one trace a limit leaves when the mesher dies of it (an
     * allocation that fails inside a C++ library usually ends in abort() or a crash). */
    uint64_t peak = (uint64_t)rep.maxrss_kb * 1024;
    /* A quarter, not half: the limit is address space, and a mesher reserves much of what it
     * maps without touching it (Gmsh 4.8.4 on the fillet dies at about 52 % resident). */
    int near_limit = memory_limit && peak > base_rss && peak - base_rss >= memory_limit / 4;
    int status = rep.wait_status;
    json_t *answer = NULL;
    if (timed_out) {
        /* A timeout is the parameters' fault only if the evaluation really had the CPU: on a
         * loaded machine it may have waited most of the time. */
        double cpu_ms = rep.cpu_us / 1000.0;
        snprintf(reason, sizeof reason, "timeout after %g s", timeout_ms / 1000.0);
        answer = worker_failed_cause(NULL, cpu_ms < 0.5 * timeout_ms ? CAUSE_ENVIRONMENT
                                                              : CAUSE_PARAMETERS, reason);
        if (answer) {
            json_object_set_new(answer, "cpu_ms", json_integer((json_int_t)cpu_ms));
            json_object_set_new(answer, "wall_ms", json_integer((json_int_t)wall_ms));
        }
    } else if (whole && in.truncated) {
        answer = worker_failed(NULL, "the evaluation's answer is too long");
    } else if (WIFSIGNALED(status)) {
        int sig = WTERMSIG(status);
        const char *name = signame(sig);
        char signame[32];
        if (!name) {
            snprintf(signame, sizeof signame, "signal %d", sig);
            name = signame;
        }
        const char *cause = CAUSE_PARAMETERS;
        if (sig == SIGSYS) {
            snprintf(reason, sizeof reason, "the sandbox refused a system call (SIGSYS)");
            cause = CAUSE_GEOMETRY;
        } else if (near_limit) {
            snprintf(reason, sizeof reason, "memory limit exceeded (%" PRIu64 " MiB): mesher "
                     "crashed: %s", memory_limit >> 20, name);
        } else if (worker_signal_is_crash(sig)) {
            snprintf(reason, sizeof reason, "mesher crashed: %s", name);
        } else {
            snprintf(reason, sizeof reason, "the evaluation was killed from outside: %s", name);
            cause = CAUSE_ENVIRONMENT;
        }
        answer = worker_failed_cause(NULL, cause, reason);
    } else if (!whole) {
        if (near_limit)
            snprintf(reason, sizeof reason, "memory limit exceeded (%" PRIu64 " MiB): mesher "
                     "exited with status %d", memory_limit >> 20, WEXITSTATUS(status));
        else
            snprintf(reason, sizeof reason, "mesher exited with status %d without an answer",
                     WEXITSTATUS(status));
        answer = worker_failed(NULL, reason);
    } else {
        json_error_t je;
        answer = json_loadb(buf, len, 0, &je);
        if (!answer) {
            answer = worker_failed(NULL, "the evaluation child answered garbage");
        } else if (near_limit && json_object_get(answer, "reason") &&
                   strncmp(json_string_value(json_object_get(answer, "reason")) ?: "",
                           "memory limit exceeded", 21) != 0) {
            /* (Not twice: the child says so itself when it knows, oom_reason.) */
            snprintf(reason, sizeof reason, "memory limit exceeded (%" PRIu64 " MiB): %s",
                     memory_limit >> 20, json_string_value(json_object_get(answer, "reason")));
            utf8_scrub(reason); /* the quoted reason may have been cut inside a character */
            json_object_set_new(answer, "reason", json_string(reason));
            json_object_set_new(answer, "cause", json_string(CAUSE_PARAMETERS));
        }
    }
    free(buf);
    /* What a fresh child's success says of the geometry, for the next requests' classes. */
    if (adapter_ops.reuse_learn && answer &&
        !strcmp(json_string_value(json_object_get(answer, "status")) ?: "", "ok") &&
        json_integer_value(json_object_get(answer, "reused")) == 0)
        g->reuse_facts = adapter_ops.reuse_learn(json_object_get(blob_json, "params"), answer,
                                                 g->reuse_facts);
    return answer;
}
