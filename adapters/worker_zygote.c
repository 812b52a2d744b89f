/* worker_zygote.c: the process model — each geometry's own process (the "zygote"): started
 * from a fresh image of the worker, sandboxed, loading the geometry under the limits, then
 * forking one child per evaluation. What a child does is worker_eval.c's.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/time.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <jansson.h>

#include "../util/io.h"
#include "../util/signame.h"
#include "adapter.h"
#include "fork_guard.h"
#include "sandbox.h"
#include "worker_int.h"

/* ---- evaluation processes ----
 *
 * Every geometry is loaded in a process of its own, the geometry's process ("zygote"), forked
 * from the worker, which itself never loads or meshes anything. The zygote confines itself
 * (adapters/sandbox.h: an unprivileged user, Landlock, seccomp) before it reads a byte of the
 * geometry, loads it under the memory limit while the worker watches the load's own timeout,
 * and then serves the geometry's evaluations until it is dropped; it dies with the geometry.
 * So nothing a geometry does while loading (a parser left broken by deep nesting, a script's
 * tail run again by a later load, options it set) can reach another geometry, and whatever a
 * script says, it runs as nobody, writes only in its own folder and starts no program.
 *
 * Why the evaluations fork from the zygote: Gmsh's results for some algorithms (9, and any that
 * iterates over pointer-ordered containers) depend on the addresses malloc hands out. Right
 * after the load the zygote sets the allocator once (one untrimmed heap with room ahead,
 * worker_prefault.c), and from then on never allocates: it reads a request into a static
 * buffer, hands it to the parked child, relays the answer through static buffers. Every
 * evaluation child of one geometry therefore starts from the very same memory image, whether
 * it was forked at the load or after any request, and the same request gives the same mesh
 * for as long as the geometry stays loaded. (Running several evaluations in one child does
 * not, in general: a process that meshed once may mesh the same request differently, as
 * Gmsh's algorithms 7 and 9 do; only the settings an adapter declares reusable share a child,
 * see "a child that serves several requests" below.) A child meshes, scores, writes its mesh
 * in the geometry's folder, answers through a pipe and is ended by the zygote; the worker
 * moves the mesh where the request asked.
 */

struct zygote_load_report {
    int32_t rc;           /* 0: loaded, serving evaluations */
    int32_t environment;  /* 1: the failure is not the geometry's (the sandbox could not start) */
    int64_t maxrss_kb;
    int32_t exec_errno;   /* the geometry process could not be started: execv's errno */
    char message[1536];
    char warning[512];    /* what the sandbox could not apply on this kernel */
    char inspection[WORKER_INSPECTION_MAX]; /* after a load: worker_inspect_loaded's text */
};

/* The geometry's process's statm, opened before the sandbox; the evaluation children read it
 * too (it names the zygote, whose memory is theirs at the fork). */
int zygote_statm = -1;
/* The worker's end for the children's answers (struct eval_frame): inherited by every child. */
static int zygote_answer_fd = -1;
static char zygote_request[ZYGOTE_MAX_REQUEST];

static int64_t children_cpu_us(void)
{
    struct rusage ru;
    if (getrusage(RUSAGE_CHILDREN, &ru) != 0)
        return 0;
    return rusage_cpu_us(&ru);
}

/* ---- the evaluation child forked ahead ----
 *
 * Where an evaluation's time went (bench/bench_pool.c measures it): the fork of a process
 * holding Gmsh and OpenCASCADE, the child's first access of each page in its new address space
 * (worker_prefault.c: tens of µs a fault on the VMs measured), and the kernel's teardown of its
 * address space at its exit. So none of these is on a request's path:
 * - The zygote keeps one child forked ahead, the spare ("parked" on a pipe of its own, its
 *   process group and seccomp filter already set): forked as soon as the geometry is loaded,
 *   and again right after each request is handed to the previous spare.
 * - While parked, the spare makes present the pages the evaluations were seen to touch (the
 *   heap copied, the pages they wrote copied, the ones they read mapped and read once).
 * - The zygote reports an evaluation as soon as its answer is whole, and reaps the child
 *   later: its exit runs beside the next evaluation.
 * The spare is a fork of the same frozen image as a fork at request time would be (the zygote
 * allocates nothing between forks, and its state never depends on a request: a geometry
 * dropped or loaded again is a new zygote and a new spare), and what it touches changes no
 * byte the mesher reads, so the same request still gives the same mesh.
 *
 * Its lifetime and limits: the spare is confined as any evaluation child (the zygote's sandbox,
 * its own no-new-processes filter before it touches anything); the request's memory limit is
 * set when the request comes, counted from the zygote's size as before (the prefault adds
 * resident pages, no address space). It has the parent-death signal (SIGKILL) like every
 * child, so a zygote or worker killed takes it along; a zygote told to stop (the end of its
 * request pipe) kills and reaps its children before it exits, and an answered child waits for
 * the zygote's SIGKILL instead of exiting on its own: no process is left behind or reparented.
 *
 * Not for an adapter that starts a program (exec): the zygote, as subreaper, waits for that
 * mesher after each evaluation to count its CPU time, which a parked child would block.
 *
 * ---- a child that serves several requests ----
 *
 * A fresh child pays the first touch of its pages again at every evaluation; a child that
 * already meshed has them. So a request the adapter declares reusable (adapter.h: settings
 * measured to mesh bit for bit as in a fresh child after any other requests of the set) may be
 * served by the child that answered the previous one of its class (struct zygote_request), the
 * "warm" child: after its answer it puts the model and options back (the adapter's
 * reuse_reset) and writes a ready byte; the zygote keeps it and hands it a later request of
 * that class once the byte came. Any other request goes to the spare as before, and the warm
 * child waits. Two warm children serve a class in turn (WARM_MAX), so that the reset of the
 * one that just answered runs beside the next evaluation instead of before it (the daemon
 * queues the next request behind the one in flight, so it comes the moment the answer has
 * gone): a request goes to a warm child of its class that is ready, else, while the class has
 * only one, to the spare (which then becomes the second: one fresh child's first touch, once),
 * else to the first of the two to be ready. A child is not kept after a failure, a refusal of
 * the sandbox, a learning evaluation, EVAL_REUSE_MAX requests or a peak memory well above the
 * geometry's
 * (worker_eval.c reuse_offer); a crash, a timeout or a kill ends it as any child; its sandbox
 * is the one every child has. */
struct parked {
    pid_t pid;
    int req, ans;    /* the request pipe's write end, the answer pipe's read end */
    int learn;       /* it reports the pages it touched after its answer (worker_prefault.c) */
    int ready;       /* a warm child: its ready byte came */
    uint64_t reuse;  /* a warm child: the class it serves */
    int64_t cpu_us;  /* a warm child: its CPU time at the end of its last evaluation */
};
#define NO_CHILD ((struct parked){0, -1, -1, 0, 0, 0, 0})
static struct parked parked = NO_CHILD;
/* A learning child that has answered: its pages are still to be read from its answer pipe. */
static struct parked learner = NO_CHILD;
/* The children kept to serve later requests of their class. */
#define WARM_MAX 2
static struct parked warm[WARM_MAX] = {NO_CHILD, NO_CHILD};

static void parked_close(struct parked *c)
{
    if (c->req >= 0)
        close(c->req);
    if (c->ans >= 0)
        close(c->ans);
    *c = NO_CHILD;
}

/* Children the zygote ended (answered ones) and has not reaped yet. */
static int unreaped;

/* Ends a child that is not waited for: reaped later (reap_ended). */
static void child_end(struct parked *c)
{
    if (c->pid) {
        kill(c->pid, SIGKILL);
        unreaped++;
    }
    parked_close(c);
}

static void fd_close(int fd)
{
    if (fd >= 0)
        close(fd);
}

/* Forks the next evaluation child, which waits for its request on a pipe. Returns 0,
 * ZYGOTE_THREADED or ZYGOTE_FORK_FAILED. `busy` (or NULL) is the running evaluation's child,
 * whose pipes the new child does not keep. No allocation (see above). */
static int park(void *handle, int cmd, int status, const struct parked *busy)
{
    /* The child runs the mesher without an exec: that is only sound in a process with one
     * thread (a mesher library that started threads at load would leave the child their
     * locks). The check reads /proc into the stack. */
    char why[256];
    if (fork_guard_single_threaded(why, sizeof why) != 0)
        return ZYGOTE_THREADED;
    int rq[2], an[2];
    if (pipe2(rq, O_CLOEXEC) != 0)
        return ZYGOTE_FORK_FAILED;
    if (pipe2(an, O_CLOEXEC) != 0) {
        close(rq[0]);
        close(rq[1]);
        return ZYGOTE_FORK_FAILED;
    }
    int learn = prefault_learning();
    pid_t parent = getpid();
    pid_t pid = fork();
    if (pid == 0) {
        if (fork_guard_parent_death(parent) != 0)
            _exit(0);
        signal(SIGPIPE, SIG_DFL);
        close(rq[1]);
        close(an[0]);
        close(cmd);
        close(status);
        if (busy) {
            fd_close(busy->req);
            fd_close(busy->ans);
        }
        fd_close(learner.req);
        fd_close(learner.ans);
        for (int i = 0; i < WARM_MAX; i++) {
            fd_close(warm[i].req);
            fd_close(warm[i].ans);
        }
        char err[512];
        int prep = evaluation_prepare(err, sizeof err);
        if (!learn)
            prefault_touch(rq[0]);
        /* (The exec adapter's child exits after its answer: the zygote waits for it, see
         * zygote_main.) Served requests past the first only in a warm child. */
        for (unsigned served = 0;; served++) {
            struct zygote_request head;
            if (io_read_exact(rq[0], &head, sizeof head) || head.len > ZYGOTE_MAX_REQUEST ||
                io_read_exact(rq[0], zygote_request, head.len))
                raise(SIGKILL); /* the zygote is gone: end as its parent-death signal would */
            evaluation_child(handle, zygote_request, head.len, an[1], zygote_answer_fd,
                             head.seq, prep ? err : NULL,
                             (adapter_ops.program ? 0 : EVAL_AWAIT_END) |
                                 (learn ? EVAL_LEARN : 0) | (head.reuse ? EVAL_REUSE : 0),
                             served);
        }
    }
    close(rq[0]);
    close(an[1]);
    if (pid < 0) {
        close(rq[1]);
        close(an[0]);
        return ZYGOTE_FORK_FAILED;
    }
    parked = (struct parked){pid, rq[1], an[0], learn, 0, 0, 0};
    return 0;
}

/* Reads the note a child writes once its answer is with the worker (struct eval_frame, no
 * answer bytes). Returns 1 when it came whole; *f is the note. */
static int read_frame(int fd, struct zygote_report *rep, struct eval_frame *f)
{
    if (io_read_exact(fd, f, sizeof *f) != 0)
        return 0;
    rep->maxrss_kb = f->maxrss_kb;
    rep->cpu_us = f->cpu_us;
    return 1;
}

/* Reaps the children that have ended (answered evaluations, a spare or a warm child killed
 * from outside) without waiting. */
static void reap_ended(void)
{
    pid_t done;
    while ((done = waitpid(-1, NULL, WNOHANG)) > 0) {
        if (done == parked.pid)
            parked_close(&parked);
        else if (done == warm[0].pid)
            parked_close(&warm[0]);
        else if (done == warm[1].pid)
            parked_close(&warm[1]);
        else if (done == learner.pid)
            learner.pid = 0; /* died before its pages were read: its pipe says so */
        else if (unreaped > 0)
            unreaped--;
    }
}

/* Ends the learning child that has answered (whose pages have come, or are not waited for). */
static void learner_end(void)
{
    child_end(&learner);
}

/* Reads warm child w's ready byte once poll says something came. Returns 1 when the child is
 * ready; else it is ended (it said no, or died). */
static int warm_read_ready(struct parked *w)
{
    uint8_t ready = 0;
    if (io_read_exact(w->ans, &ready, 1) == 0 && ready == 1) {
        w->ready = 1;
        return 1;
    }
    child_end(w);
    return 0;
}

/* How long a request of a warm child's class waits for a ready byte (a reset) before the
 * spare takes it. */
#define WARM_READY_MS 1000

/* The warm child that serves a request of class `reuse`, taken out of warm[] (NO_CHILD: the
 * spare serves it; see "a child that serves several requests"). */
static struct parked warm_take(uint64_t reuse)
{
    struct pollfd p[WARM_MAX];
    int mine = 0, i, n;
    for (i = 0; i < WARM_MAX; i++) {
        p[i] = (struct pollfd){.fd = -1, .events = POLLIN};
        if (!warm[i].pid || warm[i].reuse != reuse)
            continue;
        mine++;
        if (!warm[i].ready)
            p[i].fd = warm[i].ans;
    }
    for (int waited = 0; mine > 0; waited = 1) {
        /* A ready one of its class; else the spare while the class has one warm child (the
         * other is being made); else the first of the two to be ready. */
        for (i = 0; i < WARM_MAX; i++)
            if (warm[i].pid && warm[i].reuse == reuse && warm[i].ready) {
                struct parked c = warm[i];
                warm[i] = NO_CHILD;
                return c;
            }
        if (waited || (mine < WARM_MAX && parked.pid))
            return NO_CHILD;
        while ((n = poll(p, WARM_MAX, WARM_READY_MS)) < 0 && errno == EINTR)
            ;
        for (i = 0; i < WARM_MAX; i++) {
            if (p[i].fd < 0 || (n > 0 && !p[i].revents))
                continue;
            if (n == 0)
                child_end(&warm[i]); /* stuck in its reset */
            else
                warm_read_ready(&warm[i]);
        }
    }
    return NO_CHILD;
}

/* Keeps child c, which answered a request of class `reuse` and offers to serve another: in a
 * free place, else in place of a child of another class, else of the other one of its class
 * (the newest is kept). */
static void warm_keep(struct parked c, uint64_t reuse)
{
    int at = 0;
    for (int i = WARM_MAX - 1; i >= 0; i--)
        if (!warm[i].pid)
            at = i;
    if (warm[at].pid)
        for (int i = 0; i < WARM_MAX; i++)
            if (warm[i].reuse != reuse)
                at = i;
    child_end(&warm[at]);
    c.ready = 0;
    c.reuse = reuse;
    warm[at] = c;
}

/* Until the next request arrives: reads the learning child's pages and the warm children's
 * ready bytes when they come first, and reaps the ended children as soon as their exit is
 * through (polling for it: the zygote takes no signals). */
static void wait_request(int cmd)
{
    for (;;) {
        reap_ended();
        struct pollfd p[2 + WARM_MAX] = {{.fd = cmd, .events = POLLIN},
                                         {.fd = learner.ans, .events = POLLIN}};
        for (int i = 0; i < WARM_MAX; i++)
            p[2 + i] = (struct pollfd){.fd = warm[i].ready ? -1 : warm[i].ans, .events = POLLIN};
        int n = poll(p, 2 + WARM_MAX, unreaped ? 10 : -1);
        if (n < 0 && errno != EINTR)
            return;
        if (n > 0 && p[1].revents) {
            prefault_learn_receive(learner.ans); /* a short report is only not learned */
            learner_end();
        }
        for (int i = 0; i < WARM_MAX; i++)
            if (n > 0 && p[2 + i].revents)
                warm_read_ready(&warm[i]);
        if (n > 0 && p[0].revents)
            return;
    }
}

/* The end of the request pipe: the geometry is dropped. Ends and reaps every child first, so
 * that none outlives the zygote. Never returns. */
static void zygote_exit(void)
{
    if (parked.pid)
        kill(parked.pid, SIGKILL);
    if (learner.pid)
        kill(learner.pid, SIGKILL);
    for (int i = 0; i < WARM_MAX; i++)
        if (warm[i].pid)
            kill(warm[i].pid, SIGKILL);
    while (waitpid(-1, NULL, 0) > 0 || errno == EINTR)
        ;
    _exit(0);
}

/* Hands the request in zygote_request to child c. Returns 0, or -1 when it died waiting
 * (killed from outside): it is ended and reaped. */
static int hand_over(struct parked *c, const struct zygote_request *head)
{
    if (io_write_all(c->req, head, sizeof *head) == 0 &&
        io_write_all(c->req, zygote_request, head->len) == 0)
        return 0;
    kill(c->pid, SIGKILL);
    while (waitpid(c->pid, NULL, 0) < 0 && errno == EINTR)
        ;
    parked_close(c);
    return -1;
}

/* The zygote's loop: static buffers only (see above). Never returns. */
static void zygote_main(void *handle, int cmd, int status)
{
    int ahead = !adapter_ops.program;
    /* A parked child that died leaves a broken pipe: an error to handle, not a signal. */
    signal(SIGPIPE, SIG_IGN);
    if (ahead) {
        prefault_heap_reserve();
        prefault_init();
        park(handle, cmd, status, NULL); /* failure: tried again at the first request */
    }
    for (;;) {
        wait_request(cmd);
        struct zygote_request head;
        if (io_read_exact(cmd, &head, sizeof head) || head.len > ZYGOTE_MAX_REQUEST ||
            io_read_exact(cmd, zygote_request, head.len))
            zygote_exit();
        int64_t cpu0 = children_cpu_us();
        struct parked cur = NO_CHILD;
        int32_t spid = 0;
        struct zygote_report rep = {head.seq, ZYGOTE_STARTED, 0, 0, 0, 0};
        if (head.reuse && (cur = warm_take(head.reuse)).pid && hand_over(&cur, &head) != 0)
            cur = NO_CHILD; /* the spare takes it */
        for (int attempt = 0; attempt < 2 && !cur.pid; attempt++) {
            spid = parked.pid ? 0 : park(handle, cmd, status, NULL);
            if (spid != 0)
                break;
            cur = parked;
            parked = NO_CHILD;
            if (cur.learn && learner.ans >= 0)
                learner_end(); /* one learner at a time, and never waited for */
            if (hand_over(&cur, &head) != 0)
                spid = ZYGOTE_FORK_FAILED; /* it died parked: fork another, once */
        }
        if (cur.pid)
            spid = (int32_t)cur.pid;
        rep.pid = spid;
        if (io_write_all(status, &rep, sizeof rep))
            _exit(0);
        rep.kind = ZYGOTE_ENDED;
        if (!cur.pid) /* refused or not forked: the worker reads no report */
            continue;
        if (ahead && !parked.pid)
            park(handle, cmd, status, &cur); /* failure: tried again at the next request */
        struct eval_frame f;
        memset(&f, 0, sizeof f);
        int whole = read_frame(cur.ans, &rep, &f);
        rep.cpu_us -= cur.cpu_us; /* a warm child's time before this request is not its */
        if (whole && ahead) {
            /* The answer is with the worker, and the child now only waits for its end (a
             * learning one reports its pages first, a warm one resets and says when it is
             * ready): nothing to report, the child is ended and reaped later (reap_ended), its
             * exit beside the next evaluation. A zygote killed before that takes the child
             * along (its parent-death signal). */
            if (cur.learn) {
                learner = cur;
            } else if (f.reusable && head.reuse) {
                cur.cpu_us = f.cpu_us;
                warm_keep(cur, head.reuse);
            } else {
                child_end(&cur);
            }
            continue;
        }
        int64_t base_cpu = cur.cpu_us;
        pid_t pid = cur.pid;
        parked_close(&cur);
        int st = 0;
        struct rusage ru;
        memset(&ru, 0, sizeof ru);
        while (wait4(pid, &st, 0, &ru) < 0 && errno == EINTR)
            ;
        rep.wait_status = st;
        if (!whole) {
            rep.maxrss_kb = ru.ru_maxrss;
            rep.cpu_us = rusage_cpu_us(&ru) - base_cpu;
        }
        if (!ahead) {
            /* The exec adapter's mesher, killed with its evaluation (process group, or
             * PR_SET_PDEATHSIG): as subreaper the zygote inherits it; waiting for every child
             * here leaves no zombie and counts its CPU time with the evaluation's. */
            while (waitpid(-1, NULL, 0) > 0 || errno == EINTR)
                ;
            rep.cpu_us = children_cpu_us() - cpu0;
            if (ru.ru_maxrss > rep.maxrss_kb)
                rep.maxrss_kb = ru.ru_maxrss;
        }
        if (io_write_all(status, &rep, sizeof rep))
            _exit(0);
    }
}

static struct zygote_load_report zygote_load;

/* The geometry process's first word: the load starts now, or a report follows at once (it
 * failed before it could load). */
#define ZYGOTE_LOADING 1
#define ZYGOTE_EARLY_REPORT 0

struct zygote_phase {
    int32_t phase;
    int64_t base_rss_kb; /* resident memory before the load: what the load adds is its own */
};

static void zygote_report_early(int status, const struct zygote_load_report *r)
{
    struct zygote_phase phase = {ZYGOTE_EARLY_REPORT, 0};
    if (io_write_all(status, &phase, sizeof phase) == 0)
        io_write_all(status, r, sizeof *r);
}
/* The geometry's process before it serves evaluations: confine itself, then load the geometry
 * under the memory limit and report. Never returns. */
static void zygote_boot(struct worker *w, struct worker_geometry *g, uint64_t memory_limit,
                        int cmd, int status)
{
    struct zygote_load_report *r = &zygote_load;
    /* A mesher the exec adapter started outlives an evaluation child killed at its timeout
     * for a moment (PR_SET_PDEATHSIG then kills it); as subreaper the zygote inherits and
     * reaps it, so no zombie is left to a PID 1 that might never reap. */
    prctl(PR_SET_CHILD_SUBREAPER, 1);
    /* Told from the spare geometry process in `ps` (which has no geometry yet). */
    prctl(PR_SET_NAME, GEOMETRY_PROCESS_NAME);
    /* Temporary files of the mesher libraries (netgen's checked copy, the exec adapter's
     * folders, the Gmsh binary's $HOME/.gmsh-tmp that carries its -string options) go where
     * the sandbox lets them write. */
    setenv("TMPDIR", g->dir, 1);
    setenv("HOME", g->dir, 1);
    zygote_statm = open("/proc/self/statm", O_RDONLY | O_CLOEXEC);
    fork_guard_open(); /* the thread check before each evaluation's fork reads it */
    int exec_fd = -1;
    const char *exec_path = adapter_ops.program ? adapter_ops.program(&exec_fd) : NULL;
    struct sandbox_policy policy = {.user = w->user, .scratch = g->dir, .exec_fd = exec_fd,
                                    .exec_path = exec_path};
    if (sandbox_enter(&policy, r->warning, sizeof r->warning, r->message,
                      sizeof r->message) != 0) {
        r->rc = -1;
        r->environment = 1;
        zygote_report_early(status, r);
        _exit(0);
    }
    /* The load counts against the memory limit too. Only the soft limit: the evaluation
     * children set their own from the loaded size. */
    struct rlimit old;
    getrlimit(RLIMIT_AS, &old);
    if (memory_limit) {
        uint64_t vm, rss;
        worker_memory_of_fd(zygote_statm, &vm, &rss);
        struct rlimit rl = {vm + memory_limit, old.rlim_max};
        if (old.rlim_max != RLIM_INFINITY && rl.rlim_cur > old.rlim_max)
            rl.rlim_cur = old.rlim_max;
        setrlimit(RLIMIT_AS, &rl);
    }
    evaluation_filter_prepare();
    void *handle = NULL;
    /* From here the worker's load timeout runs: what came before (a fresh image, the mesher's
     * initialisation, the sandbox) is not the geometry's doing. */
    uint64_t vm0, rss0;
    worker_memory_of_fd(zygote_statm, &vm0, &rss0);
    struct zygote_phase phase = {ZYGOTE_LOADING, (int64_t)(rss0 / 1024)};
    if (io_write_all(status, &phase, sizeof phase))
        _exit(0);
    r->rc = adapter_ops.load(g->copy, &handle, r->message, sizeof r->message);
    setrlimit(RLIMIT_AS, &old);
    if (sandbox_refused()) {
        json_t *a = worker_refused_answer(sandbox_refused());
        snprintf(r->message, sizeof r->message, "%s",
                 json_string_value(json_object_get(a, "reason")));
        json_decref(a);
        r->rc = -1;
    }
    if (r->rc == 0)
        worker_inspect_loaded(handle, r->inspection, sizeof r->inspection);
    struct rusage ru;
    if (getrusage(RUSAGE_SELF, &ru) == 0)
        r->maxrss_kb = ru.ru_maxrss;
    if (io_write_all(status, r, sizeof *r) || r->rc != 0)
        _exit(0);
    zygote_main(handle, cmd, status);
}


#define GEOMETRY_START_BOUND_MS 120000

/* CPU time (user + system) process `pid` has used so far, in ms; 0 if unknown. */
static double process_cpu_ms(pid_t pid)
{
    char path[64], buf[1024];
    snprintf(path, sizeof path, "/proc/%d/stat", (int)pid);
    int fd = open(path, O_RDONLY | O_CLOEXEC);
    ssize_t n = fd >= 0 ? read(fd, buf, sizeof buf - 1) : -1;
    if (fd >= 0)
        close(fd);
    if (n <= 0)
        return 0;
    buf[n] = '\0';
    /* Fields after the command name, which is in parentheses and may hold anything. */
    const char *p = strrchr(buf, ')');
    unsigned long utime = 0, stime = 0;
    if (!p || sscanf(p + 2, "%*c %*d %*d %*d %*d %*d %*u %*u %*u %*u %*u %lu %lu", &utime,
                     &stime) != 2)
        return 0;
    return (double)(utime + stime) * 1000.0 / (double)sysconf(_SC_CLK_TCK);
}

/* The geometry process's command line: this worker's own program run afresh (see "evaluation
 * processes": a new image, so the geometry's memory never depends on what the worker did
 * before). The protocol pipes stay open across the exec; everything else it needs is here, but
 * for its geometry, which comes on its request pipe (struct geometry_assignment). Built before
 * the fork, into `strings` (3 x 32 bytes), so that the child only execs. */
static void geometry_argv(const struct worker *w, int cmd, int status, int answer,
                          char strings[3][32], char **argv)
{
    snprintf(strings[0], 32, "%d", cmd);
    snprintf(strings[1], 32, "%d", status);
    snprintf(strings[2], 32, "%d", answer);
    int n = 0;
    argv[n++] = w->adapter_argc > 0 ? w->adapter_argv[0] : "meshtune-worker";
    argv[n++] = "--geometry-process";
    argv[n++] = strings[0];
    argv[n++] = strings[1];
    argv[n++] = strings[2];
    argv[n++] = (char *)(w->user ? w->user : "");
    argv[n++] = sandbox_disabled ? "0" : "1";
    for (int i = 1; i < w->adapter_argc && i < GEOMETRY_ARGV_MAX; i++)
        argv[n++] = w->adapter_argv[i];
    argv[n] = NULL;
}

/* In the forked child, up to the exec: only async-signal-safe calls (signal-safety(7)), since
 * whatever the worker's libraries hold is a copy in an unknown state here. Never returns. */
static void geometry_exec(pid_t parent, char **argv, const int *close_fds, size_t nclose,
                          int cmd, int status, int answer)
{
    if (fork_guard_parent_death(parent) != 0)
        _exit(0);
    signal(SIGPIPE, SIG_DFL);
    for (size_t i = 0; i < nclose; i++)
        close(close_fds[i]);
    if (fcntl(cmd, F_SETFD, 0) == 0 && fcntl(status, F_SETFD, 0) == 0 &&
        fcntl(answer, F_SETFD, 0) == 0)
        execv("/proc/self/exe", argv);
    /* The parent words the message (strerror is not async-signal-safe). */
    struct zygote_load_report *r = &zygote_load;
    r->rc = -1;
    r->environment = 1;
    r->exec_errno = errno;
    zygote_report_early(status, r);
    _exit(0);
}

/* A geometry process started ahead: exec'd and its mesher initialised (the dynamic loading of
 * the mesher's libraries and their start-up are most of a geometry process's start), waiting
 * on its request pipe for the geometry it is to load. One per worker, started again as soon as
 * one is taken, so that a job's first evaluation does not wait for it. */
struct geometry_spare {
    pid_t pid;
    int cmd_fd, status_fd, answer_fd;
};
static struct geometry_spare spare;

/* What a geometry process is sent once it has started: the geometry it loads. Fixed-size
 * strings, read into a static buffer: its heap is the same whatever the names. */
struct geometry_assignment {
    char dir[PATH_MAX];
    char copy[PATH_MAX];
    uint64_t memory_limit;
};

static void spare_close(struct geometry_spare *sp)
{
    close(sp->cmd_fd);
    close(sp->status_fd);
    close(sp->answer_fd);
    sp->pid = 0;
}

/* Starts a geometry process (not yet given its geometry). Returns 0, or -1 with a message. */
static int geometry_spawn(struct worker *w, struct geometry_spare *out, char *err, size_t errlen)
{
    int cmd[2], st[2], an[2];
    /* The child only execs (geometry_exec), but fork itself copies a process whose other
     * threads may hold any lock: the worker has none, and refuses to fork if it ever has. */
    if (fork_guard_single_threaded(err, errlen) != 0)
        return -1;
    if (pipe2(cmd, O_CLOEXEC) != 0) {
        snprintf(err, errlen, "worker cannot create a pipe: %s", strerror(errno));
        return -1;
    }
    if (pipe2(st, O_CLOEXEC) != 0) {
        snprintf(err, errlen, "worker cannot create a pipe: %s", strerror(errno));
        close(cmd[0]);
        close(cmd[1]);
        return -1;
    }
    if (pipe2(an, O_CLOEXEC) != 0 || fcntl(an[0], F_SETFL, O_NONBLOCK) != 0) {
        snprintf(err, errlen, "worker cannot create a pipe: %s", strerror(errno));
        close(cmd[0]);
        close(cmd[1]);
        close(st[0]);
        close(st[1]);
        return -1;
    }
    char strings[3][32], *argv[GEOMETRY_ARGV_MAX + 12];
    geometry_argv(w, cmd[0], st[1], an[1], strings, argv);
    int close_fds[] = {cmd[1], st[0], an[0], fileno(w->in), fileno(w->out)};
    pid_t parent = getpid();
    memset(&zygote_load, 0, sizeof zygote_load);
    fflush(NULL);
    pid_t pid = fork();
    if (pid < 0) {
        snprintf(err, errlen, "worker cannot fork: %s", strerror(errno));
        close(cmd[0]);
        close(cmd[1]);
        close(st[0]);
        close(st[1]);
        close(an[0]);
        close(an[1]);
        return -1;
    }
    if (pid == 0)
        geometry_exec(parent, argv, close_fds, sizeof close_fds / sizeof close_fds[0], cmd[0],
                      st[1], an[1]);
    close(cmd[0]);
    close(st[1]);
    close(an[1]);
    *out = (struct geometry_spare){pid, cmd[1], st[0], an[0]};
    return 0;
}

void zygote_spare_start(struct worker *w)
{
    char err[256];
    if (!spare.pid && geometry_spawn(w, &spare, err, sizeof err) != 0)
        spare.pid = 0; /* the next geometry starts its process itself */
}

void zygote_spare_stop(void)
{
    if (!spare.pid)
        return;
    pid_t pid = spare.pid;
    spare_close(&spare); /* the end of its request pipe: it exits */
    kill(pid, SIGKILL);
    while (waitpid(pid, NULL, 0) < 0 && errno == EINTR)
        ;
}

/* Starts the geometry's process (or takes the one started ahead), gives it the geometry and
 * waits for its load, at most --load-timeout-ms. Returns 0, or -1 with a message and *cause
 * (a load failure is the geometry's; a fork failure is not). */
int zygote_start(struct worker *w, struct worker_geometry *g, uint64_t memory_limit,
                 char *err, size_t errlen, const char **cause)
{
    *cause = CAUSE_ENVIRONMENT;
    struct geometry_spare p = spare;
    spare.pid = 0;
    if (!p.pid && geometry_spawn(w, &p, err, errlen) != 0)
        return -1;
    pid_t pid = p.pid;
    g->zygote = pid;
    g->cmd_fd = p.cmd_fd;
    g->status_fd = p.status_fd;
    g->answer_fd = p.answer_fd;
    g->seq = 0;
    static struct geometry_assignment as;
    memset(&as, 0, sizeof as);
    worker_copy_str(as.dir, sizeof as.dir, g->dir);
    worker_copy_str(as.copy, sizeof as.copy, g->copy);
    as.memory_limit = memory_limit;
    /* A spare that died meanwhile has its end of the story on its status pipe, read below. */
    (void)io_write_all(g->cmd_fd, &as, sizeof as);
    memset(&zygote_load, 0, sizeof zygote_load);

    struct zygote_load_report *r = &zygote_load;
    /* Starting the geometry process (a fresh image and the mesher's initialisation) has a
     * generous bound of its own and is never the geometry's fault; the load timeout starts
     * when the process says the load does. */
    struct zygote_phase phase = {-1, 0};
    int rc = worker_read_until(g->status_fd, &phase, sizeof phase,
                               worker_now_ms() + GEOMETRY_START_BOUND_MS);
    int started = rc == 0 && phase.phase == ZYGOTE_LOADING;
    double t_load = worker_now_ms();
    double deadline = started && w->load_timeout_ms ? t_load + w->load_timeout_ms
                                                    : worker_now_ms() + GEOMETRY_START_BOUND_MS;
    if (rc == 0)
        rc = worker_read_until(g->status_fd, r, sizeof *r, deadline);
    double load_cpu_ms = rc == -2 && started ? process_cpu_ms(pid) : 0;
    if (rc == 0) {
        r->message[sizeof r->message - 1] = '\0';
        r->warning[sizeof r->warning - 1] = '\0';
        if (r->warning[0] && !w->sandbox_warned) {
            worker_log("sandbox incomplete: %s", r->warning);
            w->sandbox_warned = 1;
        }
        if (r->rc == 0) {
            r->inspection[sizeof r->inspection - 1] = '\0';
            free(g->inspection);
            g->inspection = r->inspection[0] ? strdup(r->inspection) : NULL;
            return 0;
        }
    }
    /* The load failed, timed out or killed the process: it is gone either way. */
    kill(pid, SIGKILL);
    int status = 0;
    struct rusage ru;
    memset(&ru, 0, sizeof ru);
    while (wait4(pid, &status, 0, &ru) < 0 && errno == EINTR)
        ;
    g->zygote = 0;
    close(g->cmd_fd);
    close(g->status_fd);
    close(g->answer_fd);
    uint64_t peak = (uint64_t)(rc == 0 ? r->maxrss_kb : ru.ru_maxrss) * 1024;
    uint64_t base = (uint64_t)phase.base_rss_kb * 1024;
    int near_limit = started && memory_limit && peak > base && peak - base >= memory_limit / 4;
    *cause = CAUSE_GEOMETRY;
    if (rc == -2 && !started) {
        *cause = CAUSE_ENVIRONMENT;
        snprintf(err, errlen, "the geometry process did not start within %d s",
                 GEOMETRY_START_BOUND_MS / 1000);
    } else if (rc == -2) {
        /* As for evaluations: a load that hardly had the CPU says nothing about the geometry. */
        snprintf(err, errlen, "load timed out after %g s (cpu %.0f ms, wall %.0f ms)",
                 w->load_timeout_ms / 1000.0, load_cpu_ms, worker_now_ms() - t_load);
        if (load_cpu_ms < 0.5 * w->load_timeout_ms)
            *cause = CAUSE_ENVIRONMENT;
    } else if (rc == 0 && r->exec_errno) {
        *cause = CAUSE_ENVIRONMENT;
        snprintf(err, errlen, "cannot start the geometry process: %s", strerror(r->exec_errno));
    } else if (rc == 0 && r->environment) {
        *cause = CAUSE_ENVIRONMENT;
        worker_copy_str(err, errlen, r->message);
    } else if (near_limit) {
        snprintf(err, errlen, "load exceeded the memory limit (%" PRIu64 " MiB)%s%.1200s",
                 memory_limit >> 20, rc == 0 && r->message[0] ? ": " : "",
                 rc == 0 ? r->message : "");
    } else if (rc == 0) {
        worker_copy_str(err, errlen, r->message[0] ? r->message : "cannot be loaded");
    } else if (WIFSIGNALED(status) && WTERMSIG(status) == SIGSYS) {
        /* A refused call made with signals blocked (posix_spawn blocks them all, so a
         * SystemCall ends here) cannot be turned into an error: the kernel ends the process. */
        snprintf(err, errlen, "the sandbox stopped the geometry's process (SIGSYS): the script "
                 "tried to run a program, start a process or open a network connection");
    } else if (WIFSIGNALED(status)) {
        const char *name = signame(WTERMSIG(status));
        snprintf(err, errlen, "the mesher crashed loading it: %s", name ? name : "a signal");
        if (!worker_signal_is_crash(WTERMSIG(status)) && WTERMSIG(status) != SIGSYS)
            *cause = CAUSE_ENVIRONMENT;
    } else {
        snprintf(err, errlen, "the mesher exited with status %d loading it",
                 WEXITSTATUS(status));
    }
    return -1;
}

void zygote_stop(struct worker_geometry *g)
{
    if (g->zygote <= 0)
        return;
    /* The end of its request pipe: the zygote ends and reaps its children (the spare) and
     * exits, which closes its status pipe. A zygote that does not within a second is killed;
     * its children then follow by their parent-death signal. */
    close(g->cmd_fd);
    char c;
    worker_read_until(g->status_fd, &c, 1, worker_now_ms() + 1000);
    close(g->status_fd);
    close(g->answer_fd);
    kill(g->zygote, SIGKILL);
    while (waitpid(g->zygote, NULL, 0) < 0 && errno == EINTR)
        ;
    g->zygote = 0;
}

/* The geometry process's own entry (geometry_exec): argv is "--geometry-process" CMD_FD
 * STATUS_FD ANSWER_FD USER SANDBOX then the adapter's arguments; its geometry (struct
 * geometry_assignment) comes on CMD_FD once the mesher is initialised. Not a user-facing mode:
 * it only serves the pipes its worker handed it. */
int geometry_process_main(int argc, char **argv)
{
    if (argc < 7)
        return 2;
    prefault_heap_start();
    int cmd = atoi(argv[2]), status = atoi(argv[3]);
    zygote_answer_fd = atoi(argv[4]);
    /* The children keep it across their fork, a mesher they start (exec adapter) does not. */
    fcntl(zygote_answer_fd, F_SETFD, FD_CLOEXEC);
    struct worker w;
    memset(&w, 0, sizeof w);
    w.user = argv[5][0] ? argv[5] : NULL;
    sandbox_disabled = strcmp(argv[6], "1") != 0;
    struct zygote_load_report *r = &zygote_load;
    char **rest = calloc((size_t)argc, sizeof *rest);
    if (!rest) {
        r->rc = -1;
        r->environment = 1;
        snprintf(r->message, sizeof r->message, "geometry process: out of memory");
        zygote_report_early(status, r);
        return 2;
    }
    int rest_argc = 0;
    rest[rest_argc++] = argv[0];
    for (int i = 7; i < argc; i++)
        rest[rest_argc++] = argv[i];
    signal(SIGPIPE, SIG_DFL);
    if (adapter_ops.init && adapter_ops.init(rest_argc, rest, r->message,
                                             sizeof r->message) != 0) {
        r->rc = -1;
        r->environment = 1;
        zygote_report_early(status, r);
        return 2;
    }
    /* Started ahead: the geometry comes when one is needed. The end of the pipe comes only
     * from a worker that stops this process or dies, and either also kills it
     * (zygote_spare_stop, PR_SET_PDEATHSIG); end that way at once, so that a process ending on
     * its own under a dead worker always means one that was left running. */
    static struct geometry_assignment as;
    if (io_read_exact(cmd, &as, sizeof as) != 0)
        raise(SIGKILL);
    as.dir[sizeof as.dir - 1] = as.copy[sizeof as.copy - 1] = '\0';
    struct worker_geometry g;
    memset(&g, 0, sizeof g);
    g.dir = as.dir;
    g.copy = as.copy;
    zygote_boot(&w, &g, as.memory_limit, cmd, status);
    return 0;
}
