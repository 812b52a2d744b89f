/* test_pool.c: daemon/pool.c on a real uv loop with real processes. The misbehaving workers are
 * tests/data/pool/fake-worker.sh (each request's "op" picks a way to fail); the real one is
 * build/meshtune-worker-gmsh, driven with real geometry (tests further down).
 * Run from the repository root (scripts/run-tests does).
 */
#include <dirent.h>
#include <errno.h>
#include <limits.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <criterion/criterion.h>

#include "../daemon/pool.h"
#include "../util/file.h"
#include "../util/sha256.h"

#define FAKE "tests/data/pool/fake-worker.sh"

static uv_loop_t loop;
static struct pool pool;
static int pool_closed;
static char fake_path[PATH_MAX];

struct outcome {
    int done;
    enum pool_status status;
    char reason[512];
    char worker[64];
    json_t *response; /* a reference of our own */
    uint64_t at;      /* uv_hrtime() of the callback (uv_run(ONCE) may block after it) */
};

static void on_done(const struct pool_result *r, void *data)
{
    struct outcome *o = data;
    cr_assert_eq(o->done, 0, "callback called twice");
    o->done = 1;
    o->at = uv_hrtime();
    o->status = r->status;
    snprintf(o->reason, sizeof o->reason, "%s", r->reason ? r->reason : "");
    snprintf(o->worker, sizeof o->worker, "%s", r->worker ? r->worker : "");
    o->response = json_incref(r->response);
    if (r->status == POOL_OK)
        cr_assert_null(r->reason);
    else
        cr_assert_not_null(r->reason);
}

static void outcome_clear(struct outcome *o)
{
    json_decref(o->response);
    memset(o, 0, sizeof *o);
}

static void on_pool_closed(struct pool *p)
{
    cr_assert_eq(p, &pool);
    pool_closed = 1;
}

/* Runs the loop until *flag is set; a loop that runs dry first is a bug (nothing left that could
 * ever set it). Criterion's per-test timeout catches a hang. */
static void run_until(const int *flag)
{
    while (!*flag) {
        int more = uv_run(&loop, UV_RUN_ONCE);
        cr_assert(*flag || more, "loop ran dry while waiting");
    }
}

static void on_sleep_timer(uv_timer_t *t)
{
    *(int *)t->data = 1;
    uv_close((uv_handle_t *)t, NULL);
}

static void run_for(unsigned ms)
{
    static uv_timer_t t; /* closed before we return: uv_close's callback runs in the loop */
    int fired = 0;
    uv_timer_init(&loop, &t);
    t.data = &fired;
    uv_timer_start(&t, on_sleep_timer, ms, 0);
    run_until(&fired);
    uv_run(&loop, UV_RUN_NOWAIT); /* let the close callback run */
}

static void setup(void)
{
    cr_assert_eq(prctl(PR_SET_CHILD_SUBREAPER, 1), 0);
    cr_assert_eq(uv_loop_init(&loop), 0);
    cr_assert_not_null(realpath(FAKE, fake_path), "run from the repository root");
    pool_closed = 0;
}

static void start_pool(const struct pool_options *opt)
{
    cr_assert_eq(pool_init(&pool, &loop, opt), 0);
}

static void add_adapter(const char *name, const char *exe, unsigned instances,
                        unsigned timeout_ms)
{
    struct adapter_entry e = {
        .name = (char *)name,
        .executable = (char *)exe,
        .instances = instances,
        .timeout_ms = timeout_ms,
    };
    char err[256] = "";
    cr_assert_eq(pool_add(&pool, &e, err, sizeof err), 0, "%s", err);
}

static void submit(const char *adapter, const char *op, struct outcome *o)
{
    cr_assert_eq(pool_submit(&pool, adapter, json_pack("{s:s}", "op", op), on_done, o), 0);
}

/* Submits one request and waits for its outcome. */
static void ask(const char *op, struct outcome *o)
{
    submit("fake", op, o);
    run_until(&o->done);
}

static void close_pool(void)
{
    pool_close(&pool, on_pool_closed);
    run_until(&pool_closed);
    /* Every handle really is closed: the loop has nothing left. */
    cr_assert_eq(uv_loop_close(&loop), 0, "pool left open handles");
}

static void assert_ok(struct outcome *o)
{
    cr_assert(o->done);
    cr_assert_eq(o->status, POOL_OK, "expected ok, got failed: %s", o->reason);
    cr_assert_not_null(o->response);
}

static void assert_failed(struct outcome *o, const char *reason_part)
{
    cr_assert(o->done);
    cr_assert_eq(o->status, POOL_FAILED, "expected failed (%s), got ok", reason_part);
    cr_assert(strstr(o->reason, reason_part), "reason \"%s\" lacks \"%s\"", o->reason,
              reason_part);
}

static struct pool_worker_info info(size_t i)
{
    struct pool_worker_info in;
    cr_assert_eq(pool_worker_info(&pool, i, &in), 0);
    return in;
}

/* Processes from /proc/N/stat: state, parent and group. */
struct proc_stat {
    char state;
    int ppid, pgrp;
};

static int read_stat(int pid, struct proc_stat *st)
{
    char path[64], buf[512];
    snprintf(path, sizeof path, "/proc/%d/stat", pid);
    FILE *f = fopen(path, "r");
    if (!f)
        return -1;
    size_t len = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[len] = '\0';
    const char *p = strrchr(buf, ')'); /* comm may contain spaces */
    if (!p || sscanf(p + 1, " %c %d %d", &st->state, &st->ppid, &st->pgrp) != 3)
        return -1;
    return 0;
}

/* Live (not zombie) processes whose parent is `ppid` (or, with ppid 0, whose group is `pgrp`). */
static int count_live(int ppid, int pgrp)
{
    DIR *d = opendir("/proc");
    cr_assert_not_null(d);
    int n = 0;
    struct dirent *de;
    while ((de = readdir(d))) {
        struct proc_stat st;
        if (de->d_name[0] < '0' || de->d_name[0] > '9' || read_stat(atoi(de->d_name), &st) != 0)
            continue;
        if (st.state != 'Z' && ((ppid && st.ppid == ppid) || (!ppid && st.pgrp == pgrp)))
            n++;
    }
    closedir(d);
    return n;
}

static int process_alive(int pid)
{
    struct proc_stat st;
    return read_stat(pid, &st) == 0 && st.state != 'Z';
}

/* A killed process is only gone once its exit is through; give that a moment. */
static int process_gone_soon(int pid)
{
    for (int i = 0; i < 100 && process_alive(pid); i++)
        usleep(10000);
    return !process_alive(pid);
}

/* Waits up to 10 s (a loaded machine is slow to deliver signals), returning as soon as the
 * group is gone: the outcome, not the speed, is what is checked. */
static int group_alive(int pgid)
{
    for (int i = 0; i < 1000 && count_live(0, pgid) > 0; i++)
        usleep(10000);
    return count_live(0, pgid) > 0;
}

/* The test process is a child subreaper (setup()), so anything a worker left behind is
 * reparented to us instead of init: after the pool is closed, no live child may remain, and the
 * only zombies may be such orphans (the workers themselves are reaped by the pool). */
static void assert_no_children(void)
{
    int pid, status;
    for (int i = 0; i < 100 && count_live((int)getpid(), 0) > 0; i++)
        usleep(10000);
    cr_assert_eq(count_live((int)getpid(), 0), 0, "a process outlived the pool");
    while ((pid = waitpid(-1, &status, WNOHANG)) > 0)
        cr_assert(WIFSIGNALED(status) &&
                      (WTERMSIG(status) == SIGKILL || WTERMSIG(status) == SIGTERM),
                  "orphan %d ended on its own: it was left running", pid);
    cr_assert_eq(pid, -1);
    cr_assert_eq(errno, ECHILD);
}

TestSuite(pool, .init = setup, .timeout = 30);

/* ---- answers ---- */

Test(pool, answers_are_matched_and_ids_restored)
{
    start_pool(NULL);
    add_adapter("fake", fake_path, 1, 5000);
    struct outcome a = {0}, b = {0}, c = {0};
    cr_assert_eq(pool_submit(&pool, "fake", json_pack("{s:s, s:s}", "op", "echo", "id", "job-a"),
                             on_done, &a), 0);
    cr_assert_eq(pool_submit(&pool, "fake", json_pack("{s:s, s:i}", "op", "echo", "id", 77),
                             on_done, &b), 0);
    submit("fake", "echo", &c);
    run_until(&c.done);
    cr_assert(a.done && b.done, "served in submission order");
    assert_ok(&a);
    assert_ok(&b);
    assert_ok(&c);
    cr_assert_str_eq(json_string_value(json_object_get(a.response, "id")), "job-a");
    cr_assert_eq(json_integer_value(json_object_get(b.response, "id")), 77);
    cr_assert_null(json_object_get(c.response, "id"));
    cr_assert_str_eq(json_string_value(json_object_get(a.response, "echo")), "echo");
    cr_assert_str_eq(a.worker, "fake#0");
    struct pool_worker_info in = info(0);
    cr_assert_eq(in.requests, 3);
    cr_assert_eq(in.failures, 0);
    cr_assert_eq(in.restarts, 0);
    cr_assert_gt(in.pid, 0);
    outcome_clear(&a);
    outcome_clear(&b);
    outcome_clear(&c);
    close_pool();
    assert_no_children();
}

Test(pool, worker_reported_failure_passes_through)
{
    start_pool(NULL);
    add_adapter("fake", fake_path, 1, 5000);
    struct outcome o = {0};
    ask("fail", &o);
    assert_failed(&o, "bad geometry: line 3");
    cr_assert_not_null(o.response, "the worker's own answer comes with its failure");
    cr_assert_eq(info(0).restarts, 0, "a reported failure does not cost the worker");
    cr_assert_eq(info(0).failures, 1);
    outcome_clear(&o);
    close_pool();
}

Test(pool, many_requests_on_two_workers_all_complete)
{
    start_pool(NULL);
    add_adapter("fake", fake_path, 2, 5000);
    enum { N = 40 };
    struct outcome o[N];
    memset(o, 0, sizeof o);
    for (int i = 0; i < N; i++)
        submit("fake", "echo", &o[i]);
    for (int i = 0; i < N; i++)
        run_until(&o[i].done);
    int on0 = 0, on1 = 0;
    for (int i = 0; i < N; i++) {
        assert_ok(&o[i]);
        on0 += strcmp(o[i].worker, "fake#0") == 0;
        on1 += strcmp(o[i].worker, "fake#1") == 0;
        outcome_clear(&o[i]);
    }
    cr_assert_eq(on0 + on1, N);
    cr_assert(on0 > 0 && on1 > 0, "both workers served (%d, %d)", on0, on1);
    cr_assert_eq(info(0).requests + info(1).requests, N);
    close_pool();
    assert_no_children();
}

/* Two slow requests on two workers run at the same time, each on its own worker: their
 * sleeps overlap (the fake worker reports when each began and ended), however loaded the
 * machine is. */
Test(pool, two_workers_run_in_parallel)
{
    start_pool(NULL);
    add_adapter("fake", fake_path, 2, 5000);
    run_for(100); /* both started */
    struct outcome a = {0}, b = {0};
    uint64_t t0 = uv_hrtime();
    submit("fake", "slow", &a);
    submit("fake", "slow", &b);
    run_until(&a.done);
    run_until(&b.done);
    (void)t0;
    assert_ok(&a);
    assert_ok(&b);
    json_int_t a0 = json_integer_value(json_object_get(a.response, "t0"));
    json_int_t a1 = json_integer_value(json_object_get(a.response, "t1"));
    json_int_t b0 = json_integer_value(json_object_get(b.response, "t0"));
    json_int_t b1 = json_integer_value(json_object_get(b.response, "t1"));
    cr_assert(a0 > 0 && b0 > 0, "the fake worker reports its times");
    cr_assert(a0 < b1 && b0 < a1, "the two requests ran one after the other");
    cr_assert_str_neq(a.worker, b.worker);
    outcome_clear(&a);
    outcome_clear(&b);
    close_pool();
}

static int64_t realtime_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

/* A request submitted while the only worker is busy is written behind the one in flight: the
 * worker starts it as soon as it has answered, without waiting for the pool to read that
 * answer. Here the loop does not run at all meanwhile, and the second request still starts. */
Test(pool, a_request_queued_behind_a_busy_worker_starts_without_the_pool)
{
    start_pool(NULL);
    add_adapter("fake", fake_path, 1, 10000);
    run_for(100); /* started */
    struct outcome a = {0}, b = {0};
    submit("fake", "slow", &a);
    submit("fake", "slow", &b);
    cr_assert_eq(info(0).requests, 2, "both are with the worker");
    usleep(5000 * 1000); /* both 2-s requests fit, if the second needs no loop turn */
    int64_t resumed = realtime_ns();
    run_until(&a.done);
    run_until(&b.done);
    assert_ok(&a);
    assert_ok(&b);
    json_int_t a1 = json_integer_value(json_object_get(a.response, "t1"));
    json_int_t b0 = json_integer_value(json_object_get(b.response, "t0"));
    cr_assert(a1 > 0 && b0 >= a1, "the second after the first");
    cr_assert_lt(b0, resumed, "the second started only once the loop ran again");
    cr_assert_str_eq(a.worker, b.worker);
    outcome_clear(&a);
    outcome_clear(&b);
    close_pool();
}

/* A worker that is killed (here at its request's timeout) never started the request queued
 * behind it: that one goes back to the queue and runs on the restarted worker, it does not
 * fail. */
Test(pool, a_queued_request_outlives_the_worker_that_hung_before_it)
{
    struct pool_options opt = {.timeout_grace_ms = 200, .kill_grace_ms = 300};
    start_pool(&opt);
    add_adapter("fake", fake_path, 1, 300);
    run_for(100);
    struct outcome hang = {0}, next = {0};
    submit("fake", "hang", &hang);
    submit("fake", "echo", &next);
    run_until(&hang.done);
    cr_assert_str_eq(hang.reason, "timeout after 0.3 s");
    run_until(&next.done);
    assert_ok(&next);
    cr_assert_eq(info(0).restarts, 1);
    outcome_clear(&hang);
    outcome_clear(&next);
    close_pool();
    assert_no_children();
}

/* A callback that submits the next request, and a last one that closes the pool. */
struct chain {
    int left;
    int oks;
    int done;
};

static void on_chain(const struct pool_result *r, void *data)
{
    struct chain *c = data;
    c->oks += r->status == POOL_OK;
    if (--c->left > 0) {
        cr_assert_eq(pool_submit(&pool, "fake", json_pack("{s:s}", "op", "echo"), on_chain, c),
                     0);
    } else {
        c->done = 1;
        pool_close(&pool, on_pool_closed);
        cr_assert_eq(pool_submit(&pool, "fake", json_pack("{s:s}", "op", "echo"), on_chain, c),
                     UV_ECANCELED);
    }
}

Test(pool, callbacks_may_submit_and_close)
{
    start_pool(NULL);
    add_adapter("fake", fake_path, 1, 5000);
    struct chain c = {.left = 10};
    cr_assert_eq(pool_submit(&pool, "fake", json_pack("{s:s}", "op", "echo"), on_chain, &c), 0);
    run_until(&pool_closed);
    cr_assert_eq(c.oks, 10);
    cr_assert_eq(c.left, 0);
    cr_assert_eq(uv_loop_close(&loop), 0);
    assert_no_children();
}

/* ---- failures ---- */

Test(pool, crash_is_reported_with_signal_and_worker_restarts)
{
    start_pool(NULL);
    add_adapter("fake", fake_path, 1, 5000);
    struct outcome o = {0};
    ask("segv", &o);
    assert_failed(&o, "mesher crashed: SIGSEGV");
    cr_assert_str_eq(o.reason, "mesher crashed: SIGSEGV");
    outcome_clear(&o);
    ask("abort", &o);
    cr_assert_str_eq(o.reason, "mesher crashed: SIGABRT");
    outcome_clear(&o);
    ask("echo", &o);
    assert_ok(&o);
    outcome_clear(&o);
    cr_assert_eq(info(0).restarts, 2);
    cr_assert_eq(info(0).failures, 2);
    close_pool();
    assert_no_children();
}

Test(pool, exit_mid_request_names_status_and_last_log)
{
    start_pool(NULL);
    add_adapter("fake", fake_path, 1, 5000);
    struct outcome o = {0};
    ask("exit", &o);
    cr_assert_str_eq(o.reason,
                     "worker exited with status 3 before answering (last log: fake-worker: "
                     "giving up)");
    outcome_clear(&o);
    ask("echo", &o);
    assert_ok(&o);
    outcome_clear(&o);
    close_pool();
}

/* The answer was read before the exit: the request is complete, whatever the exit says. */
Test(pool, answer_written_just_before_exit_is_not_lost)
{
    start_pool(NULL);
    add_adapter("fake", fake_path, 1, 5000);
    for (int i = 0; i < 5; i++) {
        struct outcome o = {0};
        ask("answer-then-exit", &o);
        assert_ok(&o);
        outcome_clear(&o);
        /* A request sent before the exit is noticed would fail "exited before answering"
         * (rightly: it was never answered); wait for the replacement instead. */
        run_for(100);
    }
    cr_assert_eq(info(0).failures, 0);
    close_pool();
}

/* Pipes deliver what they like: an answer cut into pieces is still one answer. */
Test(pool, answer_in_pieces_is_reassembled)
{
    start_pool(NULL);
    add_adapter("fake", fake_path, 1, 5000);
    struct outcome o = {0};
    ask("chunked", &o);
    assert_ok(&o);
    outcome_clear(&o);
    close_pool();
}

/* A second answer to one request: the first completes it, the second is garbage from an idle
 * worker, which is replaced; nobody's request fails for it. */
Test(pool, unsolicited_line_replaces_the_worker_without_failing_anyone)
{
    start_pool(NULL);
    add_adapter("fake", fake_path, 1, 5000);
    struct outcome o = {0};
    ask("twice", &o);
    assert_ok(&o);
    outcome_clear(&o);
    run_for(300);
    cr_assert_eq(info(0).restarts, 1);
    cr_assert_eq(info(0).failures, 0);
    ask("echo", &o);
    assert_ok(&o);
    outcome_clear(&o);
    close_pool();
}

Test(pool, timeout_fails_the_request_and_the_next_one_succeeds)
{
    struct pool_options opt = {.timeout_grace_ms = 200, .kill_grace_ms = 300};
    start_pool(&opt);
    add_adapter("fake", fake_path, 1, 300);
    struct outcome o = {0};
    uint64_t t0 = uv_hrtime();
    ask("hang", &o);
    double s = (o.at - t0) / 1e9;
    cr_assert_str_eq(o.reason, "timeout after 0.3 s");
    /* Not before the timeout; how much later depends on the machine's load, not on the pool. */
    cr_assert(s > 0.29, "failed after %.2f s, before the 0.3 s timeout", s);
    outcome_clear(&o);
    ask("echo", &o);
    assert_ok(&o);
    outcome_clear(&o);
    cr_assert_eq(info(0).restarts, 1);
    close_pool();
    assert_no_children();
}

Test(pool, timeout_reason_in_seconds)
{
    struct pool_options opt = {.timeout_grace_ms = 100, .kill_grace_ms = 200};
    start_pool(&opt);
    add_adapter("fake", fake_path, 1, 1000);
    struct outcome o = {0};
    ask("hang", &o);
    cr_assert_str_eq(o.reason, "timeout after 1 s");
    outcome_clear(&o);
    close_pool();
}

/* A worker that ignores SIGTERM gets SIGKILL after the grace period. */
Test(pool, timeout_escalates_to_sigkill)
{
    struct pool_options opt = {.timeout_grace_ms = 100, .kill_grace_ms = 300};
    start_pool(&opt);
    add_adapter("fake", fake_path, 1, 200);
    struct outcome o = {0};
    ask("hang-hard", &o);
    assert_failed(&o, "timeout after 0.2 s");
    int pid = info(0).pid;
    cr_assert_gt(pid, 0);
    outcome_clear(&o);
    uint64_t t0 = uv_hrtime();
    ask("echo", &o);
    double s = (o.at - t0) / 1e9;
    assert_ok(&o);
    /* After the kill grace, and (however loaded the machine) long before the hang's 1000 s. */
    cr_assert(s > 0.2 && s < 20.0, "next answer after %.2f s (kill grace 0.3 s)", s);
    cr_assert(!group_alive(pid), "the old worker's group is gone");
    outcome_clear(&o);
    close_pool();
    assert_no_children();
}

struct killer {
    int pid;
};

static void on_kill_timer(uv_timer_t *t)
{
    struct killer *k = t->data;
    cr_assert_eq(kill(k->pid, SIGKILL), 0);
    uv_close((uv_handle_t *)t, NULL);
}

Test(pool, worker_killed_from_outside_fails_request_and_restarts)
{
    start_pool(NULL);
    add_adapter("fake", fake_path, 1, 60000);
    struct outcome o = {0};
    submit("fake", "sleep", &o); /* the worker sits in `sleep 30`, which holds its stdout */
    struct killer k = {.pid = info(0).pid};
    cr_assert_gt(k.pid, 0);
    uv_timer_t t;
    uv_timer_init(&loop, &t);
    t.data = &k;
    uv_timer_start(&t, on_kill_timer, 200, 0);
    uint64_t t0 = uv_hrtime();
    run_until(&o.done);
    double s = (o.at - t0) / 1e9;
    cr_assert_str_eq(o.reason, "mesher crashed: SIGKILL");
    /* Well below the orphan's 30 s: the pool did not wait for it, however loaded the machine. */
    cr_assert_lt(s, 20.0, "noticed after %.2f s: the orphaned sleep must not hold the pipe", s);
    cr_assert(!group_alive(k.pid), "the killed worker's children were taken down");
    outcome_clear(&o);
    ask("echo", &o);
    assert_ok(&o);
    outcome_clear(&o);
    struct pool_worker_info in = info(0);
    cr_assert_eq(in.restarts, 1);
    cr_assert_neq(in.pid, k.pid);
    close_pool();
    assert_no_children();
}

/* Killed while idle: restarted, and the next request does not notice. */
Test(pool, idle_worker_killed_is_replaced)
{
    start_pool(NULL);
    add_adapter("fake", fake_path, 1, 5000);
    struct outcome o = {0};
    ask("echo", &o);
    outcome_clear(&o);
    int pid = info(0).pid;
    cr_assert_eq(kill(pid, SIGKILL), 0);
    run_for(200);
    cr_assert_eq(info(0).restarts, 1);
    ask("echo", &o);
    assert_ok(&o);
    outcome_clear(&o);
    close_pool();
    assert_no_children();
}

struct garbage_case {
    const char *op;
    const char *reason;
};

Test(pool, garbage_fails_the_request_and_the_worker_is_replaced)
{
    static const struct garbage_case cases[] = {
        {"garbage", "worker answered garbage: invalid JSON"},
        {"not-object", "worker answered garbage: a line that is not a JSON object"},
        {"wrong-id", "worker answered garbage: answer with id"},
        {"no-status", "worker answered garbage: \"status\" is not \"ok\" or \"failed\""},
        {"long-line", "worker answered garbage: line over 100000 bytes"},
    };
    struct pool_options opt = {.max_line = 100000};
    start_pool(&opt);
    add_adapter("fake", fake_path, 1, 5000);
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        struct outcome o = {0};
        ask(cases[i].op, &o);
        assert_failed(&o, cases[i].reason);
        cr_assert_null(o.response);
        outcome_clear(&o);
        ask("echo", &o);
        assert_ok(&o);
        outcome_clear(&o);
        cr_assert_eq(info(0).restarts, i + 1, "case %s", cases[i].op);
    }
    close_pool();
    assert_no_children();
}

/* The launcher prefix (for running workers elsewhere: ssh, srun, a container) comes first. */
Test(pool, launcher_prefix_runs_the_worker)
{
    start_pool(NULL);
    char *launcher[] = {"/usr/bin/env", "FAKE_LAUNCHED=via-env"};
    struct adapter_entry e = {
        .name = "fake",
        .executable = fake_path,
        .launcher = launcher,
        .nlauncher = 2,
        .instances = 1,
        .timeout_ms = 5000,
    };
    char err[256] = "";
    cr_assert_eq(pool_add(&pool, &e, err, sizeof err), 0, "%s", err);
    struct outcome o = {0};
    ask("launched", &o);
    assert_ok(&o);
    cr_assert_str_eq(json_string_value(json_object_get(o.response, "launched")), "via-env");
    outcome_clear(&o);
    ask("segv", &o); /* env exec'd the worker: its signal is still the worker's own */
    cr_assert_str_eq(o.reason, "mesher crashed: SIGSEGV");
    outcome_clear(&o);
    close_pool();
    assert_no_children();
}

/* ---- workers that cannot start ---- */

static int start_errors;
static void count_start_errors(const char *worker, const char *line, void *data)
{
    (void)data;
    cr_assert_str_eq(worker, "gone#0");
    if (strstr(line, "cannot start worker"))
        start_errors++;
}

Test(pool, missing_executable_fails_requests_without_spinning)
{
    struct pool_options opt = {.log = count_start_errors};
    start_errors = 0;
    start_pool(&opt);
    add_adapter("gone", "/nonexistent/meshtune-worker", 1, 5000);
    struct outcome o = {0};
    submit("gone", "echo", &o);
    cr_assert_eq(o.done, 0, "never called back from inside pool_submit");
    run_until(&o.done);
    cr_assert_str_eq(o.reason,
                     "cannot start worker: /nonexistent/meshtune-worker: no such file or "
                     "directory");
    cr_assert_str_eq(o.worker, "");
    outcome_clear(&o);
    run_for(1000);
    /* backoff 100, 200, 400 ms: four attempts in the first second, not thousands */
    cr_assert(start_errors >= 2 && start_errors <= 6, "%d start attempts in 1 s",
              start_errors);
    json_t *st = pool_stats(&pool);
    cr_assert_not_null(st);
    json_t *ad = json_array_get(json_object_get(st, "adapters"), 0);
    cr_assert(strstr(json_string_value(json_object_get(ad, "start_error")), "no such file"));
    json_decref(st);
    close_pool();
    assert_no_children();
}

/* A registry reload retires an adapter that never served and adds its new entry under the
 * same name: queued requests fail, the one in flight ends as usual, the old workers go, and the
 * new adapter answers. */
Test(pool, retired_adapter_is_replaced_under_its_name)
{
    struct pool_options opt = {.kill_grace_ms = 10000}; /* "slow" may finish */
    start_pool(&opt);
    add_adapter("fake", fake_path, 1, 5000);
    struct outcome busy = {0}, queued = {0}, fresh = {0};
    submit("fake", "slow", &busy);
    submit("fake", "echo", &queued);
    for (int i = 0; i < 200 && !info(0).busy; i++)
        run_for(20); /* until "slow" is with the worker (it starts slowly under load) */
    cr_assert(info(0).busy);
    int old_pid = info(0).pid;
    cr_assert(old_pid > 0);
    cr_assert_eq(pool_retire(&pool, "fake"), 0);
    cr_assert_eq(pool_retire(&pool, "fake"), UV_ENOENT);
    run_until(&queued.done);
    assert_failed(&queued, "adapter removed");
    cr_assert_eq(pool_worker_count(&pool), 0);
    add_adapter("fake", fake_path, 1, 5000);
    submit("fake", "echo", &fresh);
    run_until(&fresh.done);
    assert_ok(&fresh);
    run_until(&busy.done);
    assert_ok(&busy);
    cr_assert(process_gone_soon(old_pid), "the retired worker still runs");
    cr_assert_eq(pool_worker_count(&pool), 1);
    outcome_clear(&busy);
    outcome_clear(&queued);
    outcome_clear(&fresh);
    close_pool();
    assert_no_children();
}

Test(pool, worker_dying_at_startup_is_a_start_error)
{
    struct pool_options opt = {.restart_base_ms = 2000};
    setenv("FAKE_WORKER_STARTUP", "exit", 1);
    start_pool(&opt);
    add_adapter("fake", fake_path, 1, 5000);
    run_for(300);
    struct outcome o = {0};
    uint64_t t0 = uv_hrtime();
    ask("echo", &o);
    cr_assert_lt((o.at - t0) / 1e6, 100, "failed at once, not after the 2 s backoff");
    assert_failed(&o, "cannot start worker: ");
    assert_failed(&o, "exited with status 7 at startup (last log: fake-worker: refusing to start)");
    outcome_clear(&o);
    close_pool();
    assert_no_children();
}

/* ---- the API's edges ---- */

static void never_called(const struct pool_result *r, void *data)
{
    (void)r;
    (void)data;
    cr_assert_fail("callback of a synchronously failed submit was called");
}

Test(pool, synchronous_failures_never_call_back)
{
    start_pool(NULL);
    add_adapter("fake", fake_path, 1, 5000);
    char err[256];
    struct adapter_entry dup = {.name = "fake", .executable = fake_path, .instances = 1};
    cr_assert_eq(pool_add(&pool, &dup, err, sizeof err), UV_EEXIST);
    cr_assert(strstr(err, "already"));
    cr_assert_eq(pool_submit(&pool, "nope", json_pack("{s:s}", "op", "echo"), never_called, NULL),
                 UV_ENOENT);
    cr_assert_eq(pool_submit(&pool, "fake", json_pack("[i]", 1), never_called, NULL), UV_EINVAL);
    cr_assert_eq(pool_submit(&pool, "fake", NULL, never_called, NULL), UV_EINVAL);
    run_for(100);
    pool_close(&pool, on_pool_closed);
    cr_assert_eq(pool_submit(&pool, "fake", json_pack("{s:s}", "op", "echo"), never_called, NULL),
                 UV_ECANCELED);
    run_until(&pool_closed);
    cr_assert_eq(uv_loop_close(&loop), 0);
}

struct logged {
    int lines;
    char last[256];
};

static void on_log(const char *worker, const char *line, void *data)
{
    struct logged *l = data;
    cr_assert_str_eq(worker, "fake#0");
    l->lines++;
    snprintf(l->last, sizeof l->last, "%s", line);
}

Test(pool, stderr_lines_are_forwarded_with_the_worker_name)
{
    struct logged l = {0};
    struct pool_options opt = {.log = on_log, .log_data = &l};
    start_pool(&opt);
    add_adapter("fake", fake_path, 1, 5000);
    struct outcome o = {0};
    ask("echo", &o);
    outcome_clear(&o);
    run_for(100);
    cr_assert_eq(l.lines, 1);
    cr_assert(strncmp(l.last, "fake-worker: answering ", 23) == 0, "got \"%s\"", l.last);
    close_pool();
}

/* ---- shutdown ---- */

Test(pool, shutdown_stops_every_worker_and_leaves_no_process)
{
    struct pool_options opt = {.kill_grace_ms = 300};
    start_pool(&opt);
    add_adapter("fake", fake_path, 3, 60000);
    struct outcome orphan = {0}, busy[3], queued = {0};
    memset(busy, 0, sizeof busy);
    ask("fork-orphan", &orphan); /* leaves a `sleep 1000` in the worker's group */
    assert_ok(&orphan);
    int child = (int)json_integer_value(json_object_get(orphan.response, "child"));
    cr_assert_gt(child, 0);
    cr_assert(process_alive(child));
    for (int i = 0; i < 3; i++)
        submit("fake", "sleep", &busy[i]);
    submit("fake", "sleep", &queued); /* three workers, all busy: this one waits */
    int pids[3];
    for (int i = 0; i < 3; i++)
        pids[i] = info((size_t)i).pid;
    pool_close(&pool, on_pool_closed);
    cr_assert(queued.done, "queued requests fail before pool_close returns");
    cr_assert_str_eq(queued.reason, "pool closed");
    cr_assert_str_eq(queued.worker, "");
    uint64_t t0 = uv_hrtime();
    run_until(&pool_closed);
    double s = (uv_hrtime() - t0) / 1e9;
    /* Well below the workers' 30 s sleeps: shutdown did not wait for them. */
    cr_assert_lt(s, 20.0, "shutdown took %.2f s", s);
    for (int i = 0; i < 3; i++)
        assert_failed(&busy[i], "pool closed before the worker answered");
    cr_assert_eq(uv_loop_close(&loop), 0);
    assert_no_children();
    cr_assert(process_gone_soon(child), "the worker's own child was taken down");
    for (int i = 0; i < 3; i++)
        cr_assert(!group_alive(pids[i]), "worker %d's group is gone", i);
    outcome_clear(&orphan);
    for (int i = 0; i < 3; i++)
        outcome_clear(&busy[i]);
    outcome_clear(&queued);
}

/* An idle worker exits on stdin EOF by itself: no signal needed, shutdown is quick. */
Test(pool, shutdown_of_idle_workers_is_prompt)
{
    struct pool_options opt = {.kill_grace_ms = 5000};
    start_pool(&opt);
    add_adapter("fake", fake_path, 2, 5000);
    struct outcome o = {0};
    ask("echo", &o);
    outcome_clear(&o);
    uint64_t t0 = uv_hrtime();
    close_pool();
    double s = (uv_hrtime() - t0) / 1e9;
    /* Below the 5 s kill grace: the workers left on EOF, no signal was needed. */
    cr_assert_lt(s, 4.0, "idle shutdown took %.2f s", s);
    assert_no_children();
}

/* ---- the real gmsh worker ---- */

static char gmsh_path[PATH_MAX];
static char fillet_path[PATH_MAX];

static void add_gmsh_ship(unsigned instances, unsigned timeout_ms, uint64_t memory_limit,
                          int ship_geometry)
{
    const char *build = getenv("BUILD");
    char rel[PATH_MAX];
    snprintf(rel, sizeof rel, "%s/meshtune-worker-gmsh", build && *build ? build : "build");
    cr_assert_not_null(realpath(rel, gmsh_path), "%s: build the workers first (make)", rel);
    cr_assert_not_null(realpath("data/fillet.geo", fillet_path));
    struct adapter_entry e = {
        .name = "gmsh",
        .executable = gmsh_path,
        .instances = instances,
        .timeout_ms = timeout_ms,
        .memory_limit = memory_limit,
        .ship_geometry = ship_geometry,
    };
    /* A worker built with AddressSanitizer would turn the mesher's SIGSEGV into "exit 1"
     * (make check builds it so); let the signal be a signal, as in the shipped build. */
    const char *asan = getenv("ASAN_OPTIONS");
    char opts[1024];
    snprintf(opts, sizeof opts, "%s%shandle_segv=0", asan ? asan : "", asan && *asan ? ":" : "");
    setenv("ASAN_OPTIONS", opts, 1);
    char err[256] = "";
    cr_assert_eq(pool_add(&pool, &e, err, sizeof err), 0, "%s", err);
}

static void add_gmsh(unsigned instances, unsigned timeout_ms, uint64_t memory_limit)
{
    add_gmsh_ship(instances, timeout_ms, memory_limit, 0);
}

/* A real evaluation request for data/fillet.geo at target size 0.1 (its nominal size). */
static json_t *fillet_request(int algorithm)
{
    json_t *params = algorithm ? json_pack("{s:i}", "Mesh.Algorithm", algorithm) : json_object();
    return json_pack("{s:s, s:{s:s}, s:{s:f}, s:o}", "op", "mesh", "geometry", "path", fillet_path,
                     "metric", "size", 0.1, "params", params);
}

static void mesh_fillet(int algorithm, struct outcome *o)
{
    cr_assert_eq(pool_submit(&pool, "gmsh", fillet_request(algorithm), on_done, o), 0);
    run_until(&o->done);
}

static json_int_t elements_of(const struct outcome *o)
{
    return json_integer_value(json_object_get(json_object_get(o->response, "stats"), "elements"));
}

Test(pool, gmsh_describe_and_mesh_are_answered_and_deterministic)
{
    start_pool(NULL);
    add_gmsh(1, 30000, 0);
    struct outcome d = {0}, a = {0}, b = {0};
    cr_assert_eq(pool_submit(&pool, "gmsh", json_pack("{s:s}", "op", "describe"), on_done, &d), 0);
    run_until(&d.done);
    assert_ok(&d);
    cr_assert_str_eq(json_string_value(json_object_get(d.response, "adapter")), "gmsh");
    cr_assert_gt(json_array_size(json_object_get(d.response, "parameters")), 5);
    mesh_fillet(0, &a);
    mesh_fillet(0, &b);
    assert_ok(&a);
    assert_ok(&b);
    cr_assert_gt(elements_of(&a), 100);
    cr_assert_eq(elements_of(&a), elements_of(&b), "the same request twice, the same mesh");
    json_t *ta = json_object_get(json_object_get(a.response, "score"), "total");
    json_t *tb = json_object_get(json_object_get(b.response, "score"), "total");
    cr_assert(json_is_number(ta));
    cr_assert_eq(json_number_value(ta), json_number_value(tb));
    cr_assert_eq(info(0).restarts, 0);
    outcome_clear(&d);
    outcome_clear(&a);
    outcome_clear(&b);
    close_pool();
    assert_no_children();
}

/* Debian's Gmsh 4.8.4 segfaults on any surface with Mesh.Algorithm=8. */
Test(pool, gmsh_algorithm_8_crash_fails_and_the_next_request_succeeds)
{
    start_pool(NULL);
    add_gmsh(1, 30000, 0);
    struct outcome crash = {0}, next = {0};
    mesh_fillet(8, &crash);
    assert_failed(&crash, "crashed");
    assert_failed(&crash, "SIGSEGV");
    mesh_fillet(6, &next);
    assert_ok(&next);
    cr_assert_gt(elements_of(&next), 100);
    outcome_clear(&crash);
    outcome_clear(&next);
    close_pool();
    assert_no_children();
}

Test(pool, gmsh_requests_on_two_workers_all_complete)
{
    start_pool(NULL);
    add_gmsh(2, 30000, 0);
    enum { N = 8 };
    struct outcome o[N];
    memset(o, 0, sizeof o);
    for (int i = 0; i < N; i++)
        cr_assert_eq(pool_submit(&pool, "gmsh", fillet_request(i == 3 ? 8 : 0), on_done, &o[i]), 0);
    for (int i = 0; i < N; i++)
        run_until(&o[i].done);
    assert_ok(&o[0]);
    json_int_t first = elements_of(&o[0]);
    for (int i = 0; i < N; i++) {
        if (i == 3) {
            assert_failed(&o[i], "SIGSEGV");
        } else {
            assert_ok(&o[i]);
            cr_assert_eq(elements_of(&o[i]), first, "request %d on %s", i, o[i].worker);
        }
        outcome_clear(&o[i]);
    }
    cr_assert_gt(info(0).requests, 0);
    cr_assert_gt(info(1).requests, 0);
    close_pool();
    assert_no_children();
}

/* kill -9 of the real worker in the middle of a 2 s meshing: the request fails, the worker's
 * geometry process and meshing child (its process group) go with it, and a new worker serves. */
Test(pool, gmsh_worker_killed_mid_mesh_takes_its_children_along)
{
    start_pool(NULL);
    add_gmsh(1, 30000, 0);
    struct outcome warm = {0}, big = {0}, next = {0};
    mesh_fillet(0, &warm); /* loaded, so the big one is meshing when the kill comes */
    assert_ok(&warm);
    struct killer k = {.pid = info(0).pid};
    json_t *req = fillet_request(0);
    json_object_set_new(json_object_get(req, "params"), "Mesh.MeshSizeFactor", json_real(0.1));
    cr_assert_eq(pool_submit(&pool, "gmsh", req, on_done, &big), 0);
    uv_timer_t t;
    uv_timer_init(&loop, &t);
    t.data = &k;
    uv_timer_start(&t, on_kill_timer, 300, 0);
    run_until(&big.done);
    cr_assert_str_eq(big.reason, "mesher crashed: SIGKILL");
    cr_assert(!group_alive(k.pid), "the worker's geometry process and meshing child are gone");
    mesh_fillet(0, &next);
    assert_ok(&next);
    cr_assert_eq(elements_of(&next), elements_of(&warm));
    cr_assert_eq(info(0).restarts, 1);
    outcome_clear(&warm);
    outcome_clear(&big);
    outcome_clear(&next);
    close_pool();
    assert_no_children();
}

/* The adapter's timeout and memory limit reach the worker as its documented flags. */
Test(pool, gmsh_worker_gets_the_adapter_limits)
{
    start_pool(NULL);
    add_gmsh(1, 12345, 3ull << 30);
    struct outcome d = {0};
    cr_assert_eq(pool_submit(&pool, "gmsh", json_pack("{s:s}", "op", "describe"), on_done, &d), 0);
    run_until(&d.done);
    assert_ok(&d);
    json_t *limits = json_object_get(d.response, "limits");
    cr_assert_eq(json_integer_value(json_object_get(limits, "timeout_ms")), 12345);
    cr_assert_eq(json_integer_value(json_object_get(limits, "memory_limit")), 3ll << 30);
    outcome_clear(&d);
    close_pool();
}

/* ship_geometry: the pool reads the file and sends its bytes with the first request of each
 * worker process, and writes a mesh the worker returns inline where the request asked
 * (adapters/PROTOCOL.md); a file it cannot read fails the request with the file's name and the
 * reason, and the worker stays up for the next one. */
Test(pool, shipped_geometry_is_meshed_and_an_unreadable_one_is_named)
{
    char *bytes;
    size_t len;
    char hex[65], zeros[65], missing[PATH_MAX + 16];
    start_pool(NULL);
    add_gmsh_ship(1, 30000, 0, 1);
    cr_assert_eq(file_read(fillet_path, 0, &bytes, &len), 0);
    sha256_hex(bytes, len, hex);
    free(bytes);
    struct outcome a = {0}, gone = {0}, again = {0};
    char out[] = "/tmp/test_pool_ship_XXXXXX";
    int fd = mkstemp(out);
    cr_assert_geq(fd, 0);
    close(fd);
    json_t *req = json_pack("{s:s, s:{s:s, s:s}, s:{s:f}, s:{}}", "op", "mesh", "geometry",
                            "path", fillet_path, "sha256", hex, "metric", "size", 0.1,
                            "params");
    json_t *first = json_deep_copy(req);
    json_object_set_new(first, "output", json_pack("{s:s}", "path", out));
    cr_assert_eq(pool_submit(&pool, "gmsh", first, on_done, &a), 0);
    run_until(&a.done);
    assert_ok(&a);
    cr_assert_gt(elements_of(&a), 100);
    /* the worker sent the mesh back inline and the pool wrote it where the request asked */
    cr_assert_null(json_object_get(a.response, "mesh_base64"));
    cr_assert_eq(file_read(out, 0, &bytes, &len), 0);
    cr_expect(strstr(bytes, "$MeshFormat") == bytes, "%.40s", bytes);
    free(bytes);
    unlink(out);
    snprintf(missing, sizeof missing, "%s.missing", fillet_path);
    memset(zeros, '0', 64);
    zeros[64] = '\0';
    cr_assert_eq(pool_submit(&pool, "gmsh",
                             json_pack("{s:s, s:{s:s, s:s}, s:{s:f}, s:{}}", "op", "mesh",
                                       "geometry", "path", missing, "sha256", zeros, "metric",
                                       "size", 0.1, "params"),
                             on_done, &gone),
                 0);
    /* The failure is delivered from a zero timer; nothing else wakes the loop after it, so
     * wait in slices rather than with run_until's UV_RUN_ONCE, which would then block. */
    while (!gone.done)
        run_for(20);
    assert_failed(&gone, "cannot ship geometry");
    assert_failed(&gone, "No such file or directory");
    cr_assert_eq(pool_submit(&pool, "gmsh", req, on_done, &again), 0);
    run_until(&again.done);
    assert_ok(&again);
    cr_assert_eq(elements_of(&again), elements_of(&a));
    cr_assert_eq(info(0).restarts, 0);
    outcome_clear(&a);
    outcome_clear(&gone);
    outcome_clear(&again);
    close_pool();
    assert_no_children();
}
