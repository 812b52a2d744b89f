/* test_methods.c: daemon/methods*.c behind the real server, scheduler, store and pool (its
 * workers are tests/data/pool/fake-worker.sh, which fails every evaluation), talked to over
 * loopback as a client would. The dispatch callback wraps methods_dispatch so that a test can
 * make every calloc of one request fail: out of memory must be an error answer, never a
 * different event. Run from the repository root (scripts/run-tests does). */
#include <criterion/criterion.h>
#include <arpa/inet.h>
#include <errno.h>
#include <limits.h>
#include <netinet/in.h>
#include <poll.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include "../daemon/adapters_config.h"
#include "../daemon/config.h"
#include "../daemon/methods.h"
#include "../daemon/pool.h"
#include "../daemon/scheduler.h"
#include "../daemon/server.h"
#include "../daemon/store.h"
#include "support/adapters_fixture.h"
#include "support/alloc_fail.h"

#define FAKE "tests/data/pool/fake-worker.sh"

static struct {
    uv_loop_t loop;
    char dir[64], db[128];
    struct daemon_config cfg;
    struct store *store;
    struct pool pool;
    struct sched *sched;
    struct methods methods;
    struct server *srv;
    const char *starve; /* the method whose allocations all fail */
    int closed;
    /* While `snapping`: job 1's live progress as each job.get was answered, in order. */
    int snapping, nsnap;
    json_t *snap[8];
} t;

static int test_dispatch(void *data, struct conn *c, const struct rpc_request *req)
{
    int rc, starve = t.starve && !strcmp(req->method, t.starve);
    fail_callocs = starve ? INT_MAX : 0;
    rc = methods_dispatch(data, c, req);
    fail_callocs = 0;
    if (t.snapping && !strcmp(req->method, "job.get") && t.nsnap < 8)
        t.snap[t.nsnap++] = sched_job_progress(t.sched, 1);
    return rc;
}

static void setup(void)
{
    struct server_handlers h;
    struct sched_options so;
    struct adapter_entry e;
    char err[512], exe[PATH_MAX];
    json_t *ads, *describe;

    memset(&t, 0, sizeof t);
    snprintf(t.dir, sizeof t.dir, "/tmp/meshtune-methods-XXXXXX");
    cr_assert_not_null(mkdtemp(t.dir));
    snprintf(t.db, sizeof t.db, "%s/meshtuned.db", t.dir);
    cr_assert_eq(uv_loop_init(&t.loop), 0);
    daemon_config_init(&t.cfg);
    t.cfg.listen = malloc(sizeof(char *));
    t.cfg.listen[0] = strdup("127.0.0.1:0");
    t.cfg.nlisten = 1;
    cr_assert_eq(store_open(t.db, &t.store, err, sizeof err), 0, "%s", err);
    cr_assert_eq(pool_init(&t.pool, &t.loop, NULL), 0);
    cr_assert_not_null(realpath(FAKE, exe), "run from the repository root");
    memset(&e, 0, sizeof e);
    e.name = "gmsh";
    e.executable = exe;
    e.instances = 1;
    e.timeout_ms = 10000;
    cr_assert_eq(pool_add(&t.pool, &e, err, sizeof err), 0, "%s", err);
    memset(&so, 0, sizeof so);
    so.state_dir = t.dir;
    cr_assert_eq(sched_new(&t.sched, &t.loop, &t.pool, t.store, &so, err, sizeof err), 0, "%s",
                 err);
    ads = json_loads(test_adapters_json, 0, NULL);
    describe = json_object_get(ads, "gmsh");
    cr_assert_eq(sched_add_adapter(t.sched, "gmsh", describe, 1, err, sizeof err), 0, "%s", err);
    json_decref(ads);
    t.methods.cfg = &t.cfg;
    t.methods.sched = t.sched;
    t.methods.store = t.store;
    t.methods.pool = &t.pool;
    t.methods.loop = &t.loop;
    methods_handlers(&t.methods, &h);
    h.dispatch = test_dispatch; /* the methods' own, wrapped */
    cr_assert_eq(server_start(&t.srv, &t.loop, &t.cfg, &h, err, sizeof err), 0, "%s", err);
}

static void on_server_closed(void *data)
{
    (void)data;
    t.closed++;
}

static void on_sched_closed(void *data)
{
    (void)data;
    t.methods.sched = NULL;
    t.closed++;
}

static void on_pool_closed(struct pool *p)
{
    (void)p;
    t.closed++;
}

static void teardown(void)
{
    char cmd[128];
    int i;
    t.methods.shutting_down = 1;
    server_stop_listening(t.srv);
    sched_close(t.sched, on_sched_closed, NULL);
    pool_close(&t.pool, on_pool_closed);
    server_close(t.srv, on_server_closed, NULL);
    for (i = 0; i < 100000 && t.closed < 3; i++)
        uv_run(&t.loop, UV_RUN_ONCE);
    cr_assert_eq(t.closed, 3, "shutdown did not finish");
    uv_run(&t.loop, UV_RUN_NOWAIT);
    server_free(t.srv);
    methods_free(&t.methods);
    store_close(t.store);
    daemon_config_free(&t.cfg);
    uv_loop_close(&t.loop);
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", t.dir);
    cr_expect_eq(system(cmd), 0);
}

static int client_connect(void)
{
    struct sockaddr_in sa;
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    cr_assert_geq(fd, 0);
    memset(&sa, 0, sizeof sa);
    sa.sin_family = AF_INET;
    sa.sin_port = htons((uint16_t)server_port(t.srv));
    sa.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    cr_assert_eq(connect(fd, (struct sockaddr *)&sa, sizeof sa), 0, "%s", strerror(errno));
    return fd;
}

/* Sends every line in one write, so that the server handles them in one read: nothing else
 * (no evaluation answer, no timer) runs between them. */
static void client_send(int fd, const char *s)
{
    size_t n = strlen(s);
    while (n) {
        ssize_t w = send(fd, s, n, MSG_NOSIGNAL);
        cr_assert_gt(w, 0, "send: %s", strerror(errno));
        s += w;
        n -= (size_t)w;
    }
}

/* The next `n` lines, parsed, into msgs[]; the loop turns while it waits (10 s at most). */
static void client_read(int fd, json_t **msgs, int n)
{
    static char buf[1 << 20];
    static size_t len;
    int got = 0, idle = 0;
    while (got < n) {
        char *nl = memchr(buf, '\n', len);
        if (nl) {
            msgs[got] = json_loadb(buf, (size_t)(nl - buf), 0, NULL);
            cr_assert_not_null(msgs[got], "not JSON: %.*s", (int)(nl - buf), buf);
            got++;
            len -= (size_t)(nl + 1 - buf);
            memmove(buf, nl + 1, len);
            continue;
        }
        struct pollfd p = {.fd = fd, .events = POLLIN};
        uv_run(&t.loop, UV_RUN_NOWAIT);
        if (poll(&p, 1, 1) == 1) {
            ssize_t r = recv(fd, buf + len, sizeof buf - len, 0);
            cr_assert_gt(r, 0, "the connection closed");
            len += (size_t)r;
            idle = 0;
        } else {
            cr_assert_lt(++idle, 10000, "no answer");
        }
    }
}

#define SUBMIT                                                                                  \
    "{\"jsonrpc\":\"2.0\",\"id\":1,\"method\":\"job.submit\",\"params\":{\"project\":\"p\","  \
    "\"geometry\":{\"format\":\"geo\",\"content\":\"Point(1) = {0,0,0};\\n\"},"                 \
    "\"metric\":{\"size\":0.1},\"variables\":[{\"name\":\"Mesh.MeshSizeFactor\",\"min\":0.5,"   \
    "\"max\":2}],\"ga\":{\"preset\":\"fast\"},\"seed\":1}}\n"

static int error_code(const json_t *msg)
{
    return (int)json_integer_value(json_object_get(json_object_get(msg, "error"), "code"));
}

TestSuite(methods, .init = setup, .fini = teardown);

/* A job.watch that cannot get memory for its watch answers -32603. The job is running: a
 * job.done for it would tell the client it ended. */
Test(methods, watch_out_of_memory_is_an_error_not_job_done)
{
    json_t *m[4];
    int fd = client_connect();
    /* A watch of no job first: the connection's watch list exists from then on, so what the
     * starved watch below cannot allocate is the watch itself. */
    client_send(fd, "{\"jsonrpc\":\"2.0\",\"id\":9,\"method\":\"job.watch\","
                    "\"params\":{\"job\":99}}\n");
    client_read(fd, m, 1);
    cr_assert_eq(error_code(m[0]), RPC_JOB_NOT_FOUND, "%s", json_dumps(m[0], 0));
    json_decref(m[0]);
    /* Job 1 is running while the three requests are handled in one read. */
    t.starve = "job.watch";
    client_send(fd, SUBMIT
                "{\"jsonrpc\":\"2.0\",\"id\":2,\"method\":\"job.watch\",\"params\":{\"job\":1}}\n"
                "{\"jsonrpc\":\"2.0\",\"id\":3,\"method\":\"job.get\",\"params\":{\"job\":1}}\n");
    client_read(fd, m, 3);
    cr_assert_eq(json_integer_value(json_object_get(json_object_get(m[0], "result"), "job")), 1,
                 "job.submit: %s", json_dumps(m[0], 0));
    cr_expect_eq(json_integer_value(json_object_get(m[1], "id")), 2, "%s", json_dumps(m[1], 0));
    cr_expect_eq(error_code(m[1]), RPC_INTERNAL_ERROR, "%s", json_dumps(m[1], 0));
    cr_expect_null(json_object_get(m[2], "method"), "a notification before the next answer: %s",
                   json_dumps(m[2], 0));
    cr_expect_eq(json_integer_value(json_object_get(m[2], "id")), 3, "%s", json_dumps(m[2], 0));
    for (int i = 0; i < 3; i++)
        json_decref(m[i]);
    /* With memory again, the same watch works. */
    t.starve = NULL;
    client_send(fd, "{\"jsonrpc\":\"2.0\",\"id\":4,\"method\":\"job.watch\",\"params\":{\"job\":1}}\n");
    client_read(fd, m, 1);
    cr_expect_eq(json_integer_value(json_object_get(m[0], "id")), 4, "%s", json_dumps(m[0], 0));
    cr_expect_not_null(json_object_get(m[0], "result"), "%s", json_dumps(m[0], 0));
    json_decref(m[0]);
    close(fd);
}

/* history.query's rows (one per stored evaluation) without memory: -32603, not a crash. */
Test(methods, history_out_of_memory_is_an_error)
{
    json_t *m[2], *res;
    char line[512], hash[65];
    int fd = client_connect(), i;
    const char *state = "queued";
    client_send(fd, SUBMIT);
    client_read(fd, m, 1);
    res = json_object_get(m[0], "result");
    cr_assert_not_null(res, "%s", json_dumps(m[0], 0));
    snprintf(hash, sizeof hash, "%s", json_string_value(json_object_get(res, "geometry")));
    json_decref(m[0]);
    /* The fake worker fails every evaluation: the job ends soon, its failures stored (a minute
     * at most, however loaded the machine). */
    uint64_t deadline = uv_hrtime() + 60 * (uint64_t)1000000000;
    for (i = 0; uv_hrtime() < deadline && (!strcmp(state, "queued") || !strcmp(state, "running"));
         i++) {
        static char st[32];
        client_send(fd, "{\"jsonrpc\":\"2.0\",\"id\":2,\"method\":\"job.get\","
                        "\"params\":{\"job\":1}}\n");
        client_read(fd, m, 1);
        snprintf(st, sizeof st, "%s",
                 json_string_value(json_object_get(json_object_get(m[0], "result"), "state")));
        state = st;
        json_decref(m[0]);
        for (int k = 0; k < 10; k++)
            uv_run(&t.loop, UV_RUN_NOWAIT);
        usleep(2000);
    }
    cr_assert(strcmp(state, "queued") && strcmp(state, "running"), "job 1 is still %s", state);
    snprintf(line, sizeof line,
             "{\"jsonrpc\":\"2.0\",\"id\":3,\"method\":\"history.query\","
             "\"params\":{\"geometry\":\"%s\"}}\n", hash);
    client_send(fd, line);
    client_read(fd, m, 1);
    cr_assert_gt(json_array_size(json_object_get(json_object_get(m[0], "result"),
                                                 "evaluations")),
                 0, "no stored evaluations to query: %s", json_dumps(m[0], 0));
    json_decref(m[0]);
    t.starve = "history.query";
    snprintf(line, sizeof line,
             "{\"jsonrpc\":\"2.0\",\"id\":4,\"method\":\"history.query\","
             "\"params\":{\"geometry\":\"%s\"}}\n"
             "{\"jsonrpc\":\"2.0\",\"id\":5,\"method\":\"server.info\"}\n", hash);
    client_send(fd, line);
    client_read(fd, m, 2);
    t.starve = NULL;
    cr_expect_eq(json_integer_value(json_object_get(m[0], "id")), 4, "%s", json_dumps(m[0], 0));
    cr_expect_eq(error_code(m[0]), RPC_INTERNAL_ERROR, "%s", json_dumps(m[0], 0));
    cr_expect_not_null(json_object_get(m[1], "result"), "%s", json_dumps(m[1], 0));
    json_decref(m[0]);
    json_decref(m[1]);
    close(fd);
}

/* job.get's progress as proto/PROTOCOL.md orders it, from the scheduler's live object. */
static json_t *expected_progress(const json_t *live)
{
    static const char *const fields[] = {
        "generation", "max_generations", "evaluations", "meshes", "max_iterations", "clones",
        "cached", "failures", "best_score", "default_score", "elapsed_s", "observed",
        "inflight", "study_points", NULL};
    json_t *o = json_object();
    for (size_t i = 0; fields[i]; i++)
        if (json_object_get(live, fields[i]))
            json_object_set(o, fields[i], json_object_get(live, fields[i]));
    if (!json_object_get(o, "max_generations"))
        json_object_set_new(o, "max_generations", json_null());
    return o;
}

/* job.get keeps a running job's live part as text and writes only its clock fields per
 * request (daemon/methods_status.c): every answer, the first after an evaluation changed the
 * job and the ones after it in the same turn of the loop, says what the scheduler's live object
 * said as the answer was made (test_dispatch keeps it), byte for byte, the clock included. */
Test(methods, job_get_from_kept_text_is_the_live_progress)
{
    json_t *m[3];
    int fd = client_connect(), compared = 0, changes = 0;
    char last[4096] = "";
    client_send(fd, SUBMIT);
    client_read(fd, m, 1);
    cr_assert_not_null(json_object_get(m[0], "result"), "%s", json_dumps(m[0], 0));
    json_decref(m[0]);
    uint64_t deadline = uv_hrtime() + 60 * (uint64_t)1000000000;
    while (uv_hrtime() < deadline) {
        json_t *live, *want;
        client_send(fd, "{\"jsonrpc\":\"2.0\",\"id\":2,\"method\":\"job.get\",\"params\":{\"job\":1}}\n"
                        "{\"jsonrpc\":\"2.0\",\"id\":3,\"method\":\"job.get\",\"params\":{\"job\":1}}\n"
                        "{\"jsonrpc\":\"2.0\",\"id\":4,\"method\":\"job.get\",\"params\":{\"job\":1}}\n");
        t.nsnap = 0;
        t.snapping = 1;
        client_read(fd, m, 3);
        t.snapping = 0;
        cr_assert_eq(t.nsnap, 3);
        live = t.snap[2];
        if (!t.snap[0] || !live) { /* ended */
            for (int i = 0; i < 3; i++) {
                json_decref(t.snap[i]);
                json_decref(m[i]);
            }
            break;
        }
        char *ws = NULL;
        for (int i = 0; i < 3; i++) {
            json_t *r = json_object_get(m[i], "result");
            char *got = json_dumps(json_object_get(r, "progress"), JSON_COMPACT);
            cr_assert_not_null(t.snap[i], "job 1 ended between two answers of one read");
            want = expected_progress(t.snap[i]);
            free(ws);
            ws = json_dumps(want, JSON_COMPACT);
            cr_assert_not_null(got, "%s", json_dumps(m[i], 0));
            cr_assert_str_eq(got, ws, "answer %d", i);
            cr_assert(json_equal(json_object_get(r, "state"), json_object_get(t.snap[i], "state")));
            cr_assert(json_equal(json_object_get(r, "best_score"),
                                 json_object_get(t.snap[i], "best_score")));
            free(got);
            json_decref(m[i]);
            if (i < 2) {
                json_decref(want);
                json_decref(t.snap[i]);
            }
        }
        /* Without the clock: how often the job changed between the rounds. */
        json_object_del(want, "elapsed_s");
        json_object_del(want, "inflight");
        free(ws);
        ws = json_dumps(want, JSON_COMPACT);
        changes += strcmp(ws, last) != 0;
        snprintf(last, sizeof last, "%s", ws);
        free(ws);
        json_decref(want);
        json_decref(live);
        compared++;
        for (int k = 0; k < 10; k++)
            uv_run(&t.loop, UV_RUN_NOWAIT);
        usleep(1000);
    }
    cr_assert_gt(compared, 0, "job 1 was never running");
    cr_assert_gt(changes, 1, "the job never changed while it ran");
    close(fd);
}
