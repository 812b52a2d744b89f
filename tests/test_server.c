/* test_server.c: daemon/server.c and daemon/conn.c on a real loop and real loopback sockets,
 * with a dispatch callback of the test's own (the server knows nothing of the methods):
 * accepting after an allocation failure, answers in order, the too-large answer, the memory
 * budget over all connections, whose slot a newcomer takes when every one is taken, and the
 * -32006 line at shutdown. */
#include <criterion/criterion.h>
#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include "../daemon/config.h"
#include "../daemon/server.h"
#include "support/alloc_fail.h"

/* ---- the server under test ---- */

struct fixture {
    uv_loop_t loop;
    struct daemon_config cfg;
    struct server *srv;
    int closed;
    size_t answered;
};

/* Answers every request with {"echo": method} or, for "big", a result of `big` bytes; "later"
 * is answered {"later": true} from a timer, 20 ms on, through a reserved place. */
static size_t big_answer;
static int later_fired;

struct later {
    uv_timer_t timer;
    struct conn_line *place;
    json_t *id;
};

static void later_closed(uv_handle_t *h)
{
    struct later *l = h->data;
    json_decref(l->id);
    free(l);
}

static void later_fire(uv_timer_t *t)
{
    struct later *l = t->data;
    size_t n = 0;
    char *line = rpc_result_line(l->id, json_pack("{s:b}", "later", 1), &n);
    conn_reserved_send(l->place, l->id, line, n);
    later_fired++;
    uv_close((uv_handle_t *)&l->timer, later_closed);
}

static int answer_later(struct fixture *f, struct conn *c, const struct rpc_request *req)
{
    struct later *l = calloc(1, sizeof(*l));
    cr_assert_not_null(l);
    cr_assert_not_null(l->place = conn_reserve(c));
    l->id = json_incref(req->id);
    cr_assert_eq(uv_timer_init(&f->loop, &l->timer), 0);
    l->timer.data = l;
    cr_assert_eq(uv_timer_start(&l->timer, later_fire, 20, 0), 0);
    f->answered++;
    return 0;
}

static int echo_dispatch(void *data, struct conn *c, const struct rpc_request *req)
{
    struct fixture *f = data;
    json_t *res;
    size_t n = 0;
    char *line;
    if (!strcmp(req->method, "later"))
        return answer_later(f, c, req);
    if (!strcmp(req->method, "watch"))
        conn_set_watching(c, 1); /* as job.watch does: the connection waits for events */
    if (!strcmp(req->method, "big")) {
        char *s = malloc(big_answer + 1);
        cr_assert_not_null(s);
        memset(s, 'x', big_answer);
        s[big_answer] = '\0';
        res = json_pack("{s:s}", "blob", s);
        free(s);
    } else {
        res = json_pack("{s:s}", "echo", req->method);
    }
    line = rpc_result_line(req->id, res, &n);
    if (!line)
        return -1;
    f->answered++;
    if (req->has_id)
        conn_send_answer(c, req->id, line, n);
    else
        free(line);
    return 0;
}

static void fixture_start(struct fixture *f, void (*tune)(struct daemon_limits *))
{
    struct server_handlers h = {.dispatch = echo_dispatch, .conn_closed = NULL, .data = f};
    char err[256];
    memset(f, 0, sizeof(*f));
    cr_assert_eq(uv_loop_init(&f->loop), 0);
    daemon_config_init(&f->cfg);
    f->cfg.listen = malloc(sizeof(char *));
    cr_assert_not_null(f->cfg.listen);
    f->cfg.listen[0] = strdup("127.0.0.1:0");
    f->cfg.nlisten = 1;
    if (tune)
        tune(&f->cfg.limits);
    cr_assert_eq(server_start(&f->srv, &f->loop, &f->cfg, &h, err, sizeof err), 0, "%s", err);
    cr_assert_gt(server_port(f->srv), 0);
}

static void on_closed(void *data)
{
    ((struct fixture *)data)->closed = 1;
}

static void fixture_stop(struct fixture *f)
{
    int i;
    server_close(f->srv, on_closed, f);
    for (i = 0; i < 10000 && !f->closed; i++)
        uv_run(&f->loop, UV_RUN_ONCE);
    cr_assert(f->closed, "the server did not close");
    server_free(f->srv);
    uv_run(&f->loop, UV_RUN_NOWAIT);
    cr_expect_eq(uv_loop_close(&f->loop), 0, "a handle outlived the server");
    daemon_config_free(&f->cfg);
}

/* ---- a blocking client, the loop turned while it waits ---- */

static int client_connect(struct fixture *f)
{
    struct sockaddr_in sa;
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    cr_assert_geq(fd, 0);
    memset(&sa, 0, sizeof sa);
    sa.sin_family = AF_INET;
    sa.sin_port = htons((uint16_t)server_port(f->srv));
    sa.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    /* Completes in the kernel's backlog, before the loop has accepted anything. */
    cr_assert_eq(connect(fd, (struct sockaddr *)&sa, sizeof sa), 0, "%s", strerror(errno));
    return fd;
}

static void client_send(int fd, const char *s, size_t n)
{
    while (n) {
        ssize_t w = send(fd, s, n, MSG_NOSIGNAL);
        cr_assert_gt(w, 0, "send: %s", strerror(errno));
        s += w;
        n -= (size_t)w;
    }
}

static void client_line(int fd, const char *line)
{
    client_send(fd, line, strlen(line));
}

/* Reads until `lines` LFs or EOF (-1 returned then, with what came in buf), turning the loop
 * in between. Fails the test after 10 s of nothing; a passing run never waits that long. */
static ssize_t client_read(struct fixture *f, int fd, char *buf, size_t cap, int lines)
{
    size_t len = 0;
    int seen = 0, idle = 0;
    while (seen < lines) {
        struct pollfd p = {.fd = fd, .events = POLLIN};
        uv_run(&f->loop, UV_RUN_NOWAIT);
        if (poll(&p, 1, 1) == 1) {
            ssize_t r = recv(fd, buf + len, cap - 1 - len, 0);
            if (r <= 0) {
                buf[len] = '\0';
                return -1;
            }
            for (ssize_t i = 0; i < r; i++)
                seen += buf[len + (size_t)i] == '\n';
            len += (size_t)r;
            cr_assert_lt(len, cap - 1, "more than the test expected");
            idle = 0;
        } else if (++idle > 10000) {
            cr_assert_fail("no answer from the server");
        }
    }
    buf[len] = '\0';
    return (ssize_t)len;
}

/* Parses the one line in buf as an error and checks its code and data.limit. */
static void expect_limit_error(const char *buf, json_int_t id, const char *limit)
{
    json_t *msg = json_loads(buf, 0, NULL), *err;
    cr_assert_not_null(msg, "%s", buf);
    err = json_object_get(msg, "error");
    if (id >= 0)
        cr_expect_eq(json_integer_value(json_object_get(msg, "id")), id, "%s", buf);
    cr_expect_eq(json_integer_value(json_object_get(err, "code")), RPC_LIMIT_EXCEEDED, "%s",
                 buf);
    cr_expect_str_eq(json_string_value(json_object_get(json_object_get(err, "data"), "limit")),
                     limit, "%s", buf);
    json_decref(msg);
}

/* ---- tests ---- */

/* libuv stops accepting when a connection callback returns without uv_accept: one failed
 * allocation must not make the daemon deaf. */
Test(server, keeps_accepting_after_an_allocation_failure)
{
    struct fixture f;
    char buf[4096];
    int a, b;
    fixture_start(&f, NULL);
    a = client_connect(&f);
    fail_callocs = 1; /* the connection's own memory */
    for (int i = 0; i < 50 && fail_callocs; i++)
        uv_run(&f.loop, UV_RUN_NOWAIT);
    fail_callocs = 0;
    /* The refused client is closed, not left hanging. */
    client_line(a, "{\"jsonrpc\":\"2.0\",\"id\":1,\"method\":\"x\"}\n");
    cr_expect_eq(client_read(&f, a, buf, sizeof buf, 1), -1, "got '%s'", buf);
    close(a);
    b = client_connect(&f);
    client_line(b, "{\"jsonrpc\":\"2.0\",\"id\":2,\"method\":\"ping\"}\n");
    cr_assert_gt(client_read(&f, b, buf, sizeof buf, 1), 0);
    cr_expect(strstr(buf, "\"echo\":\"ping\"") != NULL, "%s", buf);
    close(b);
    fixture_stop(&f);
}

/* A second failure while the first refused connection is still closing: that connection
 * waits for the refuse handle, is taken once it is free (and served, the memory being back),
 * and the listener goes on accepting. */
Test(server, two_allocation_failures_in_a_row)
{
    struct fixture f;
    char buf[4096];
    int a, b, c;
    fixture_start(&f, NULL);
    a = client_connect(&f);
    b = client_connect(&f);
    fail_callocs = 2;
    for (int i = 0; i < 50 && fail_callocs; i++)
        uv_run(&f.loop, UV_RUN_NOWAIT);
    fail_callocs = 0;
    cr_expect_eq(client_read(&f, a, buf, sizeof buf, 1), -1);
    client_line(b, "{\"jsonrpc\":\"2.0\",\"id\":2,\"method\":\"ping\"}\n");
    cr_assert_gt(client_read(&f, b, buf, sizeof buf, 1), 0);
    cr_expect(strstr(buf, "\"id\":2") != NULL, "%s", buf);
    c = client_connect(&f);
    client_line(c, "{\"jsonrpc\":\"2.0\",\"id\":3,\"method\":\"ping\"}\n");
    cr_assert_gt(client_read(&f, c, buf, sizeof buf, 1), 0);
    cr_expect(strstr(buf, "\"id\":3") != NULL, "%s", buf);
    close(a);
    close(b);
    close(c);
    fixture_stop(&f);
}

Test(server, answers_keep_the_order_of_requests)
{
    struct fixture f;
    static char buf[1 << 20];
    char req[128], *p;
    int fd, i;
    fixture_start(&f, NULL);
    fd = client_connect(&f);
    for (i = 0; i < 500; i++) {
        int n = snprintf(req, sizeof req, "{\"jsonrpc\":\"2.0\",\"id\":%d,\"method\":\"m%d\"}\n", i,
                         i);
        client_send(fd, req, (size_t)n);
    }
    cr_assert_gt(client_read(&f, fd, buf, sizeof buf, 500), 0);
    for (i = 0, p = buf; i < 500; i++) {
        char want[64];
        snprintf(want, sizeof want, "\"id\":%d,", i);
        cr_assert(!strncmp(strstr(p, "\"id\":"), want, strlen(want)), "answer %d out of order", i);
        p = strchr(p, '\n') + 1;
    }
    close(fd);
    fixture_stop(&f);
}

/* An answer worked out later still comes before the answers to the requests after it. */
Test(server, an_answer_sent_later_keeps_its_place)
{
    struct fixture f;
    char buf[4096], *second;
    int fd;
    fixture_start(&f, NULL);
    fd = client_connect(&f);
    client_line(fd, "{\"jsonrpc\":\"2.0\",\"id\":1,\"method\":\"later\"}\n"
                    "{\"jsonrpc\":\"2.0\",\"id\":2,\"method\":\"ping\"}\n");
    cr_assert_gt(client_read(&f, fd, buf, sizeof buf, 2), 0);
    second = strchr(buf, '\n') + 1;
    cr_expect(!strncmp(buf, "{\"jsonrpc\":\"2.0\",\"id\":1,\"result\":{\"later\":true}}", 47),
              "%s", buf);
    cr_expect(strstr(second, "\"id\":2") != NULL, "%s", buf);
    close(fd);
    fixture_stop(&f);
}

/* The client goes before its answer is ready: the place is released, nothing else happens. */
Test(server, an_answer_for_a_closed_connection_is_dropped)
{
    struct fixture f;
    int fd, i;
    fixture_start(&f, NULL);
    fd = client_connect(&f);
    client_line(fd, "{\"jsonrpc\":\"2.0\",\"id\":1,\"method\":\"later\"}\n");
    for (i = 0; i < 1000 && f.answered == 0; i++)
        uv_run(&f.loop, UV_RUN_NOWAIT);
    close(fd);
    for (i = 0; i < 50000 && server_connections(f.srv) > 0; i++)
        uv_run(&f.loop, UV_RUN_NOWAIT);
    cr_assert_eq(server_connections(f.srv), 0);
    /* The timer fires after the connection is gone. */
    for (i = 0; i < 100000 && !later_fired; i++)
        uv_run(&f.loop, UV_RUN_ONCE);
    cr_assert_eq(later_fired, 1);
    fixture_stop(&f);
}

static void small_output(struct daemon_limits *l)
{
    l->max_output = 4096;
}

/* An answer that can never fit is an error answer to the same id; the connection stays. */
Test(server, a_too_large_answer_is_an_error_answer)
{
    struct fixture f;
    char buf[8192];
    int fd;
    fixture_start(&f, small_output);
    big_answer = 10000;
    fd = client_connect(&f);
    client_line(fd, "{\"jsonrpc\":\"2.0\",\"id\":5,\"method\":\"big\"}\n");
    cr_assert_gt(client_read(&f, fd, buf, sizeof buf, 1), 0, "%s", buf);
    expect_limit_error(buf, 5, "max_output");
    client_line(fd, "{\"jsonrpc\":\"2.0\",\"id\":6,\"method\":\"ping\"}\n");
    cr_assert_gt(client_read(&f, fd, buf, sizeof buf, 1), 0);
    cr_expect(strstr(buf, "\"echo\":\"ping\"") != NULL, "%s", buf);
    close(fd);
    fixture_stop(&f);
}

static void small_budget(struct daemon_limits *l)
{
    l->max_memory = 256 * 1024;
    l->max_line = 4u << 20;
}

/* The connection that would take the daemon past max_memory is told and closed; the others
 * are served, and its memory is given back. */
Test(server, the_connection_over_the_memory_budget_is_refused)
{
    struct fixture f;
    static char buf[1 << 16];
    size_t part = 512 * 1024;
    char *blob = malloc(part);
    int hog, other;
    cr_assert_not_null(blob);
    memset(blob, ' ', part);
    blob[0] = '{';
    fixture_start(&f, small_budget);
    other = client_connect(&f);
    hog = client_connect(&f);
    client_line(other, "{\"jsonrpc\":\"2.0\",\"id\":1,\"method\":\"ping\"}\n");
    cr_assert_gt(client_read(&f, other, buf, sizeof buf, 1), 0);
    /* Half a megabyte of one line, no LF: within max_line, past the budget. */
    client_send(hog, blob, part);
    cr_assert_gt(client_read(&f, hog, buf, sizeof buf, 1), 0, "no line for the hog");
    expect_limit_error(buf, -1, "max_memory");
    cr_expect_eq(client_read(&f, hog, buf, sizeof buf, 1), -1, "the hog must be closed");
    close(hog);
    client_line(other, "{\"jsonrpc\":\"2.0\",\"id\":2,\"method\":\"ping\"}\n");
    cr_assert_gt(client_read(&f, other, buf, sizeof buf, 1), 0);
    cr_expect(strstr(buf, "\"id\":2") != NULL, "%s", buf);
    cr_expect_lt(server_memory(f.srv), 128 * 1024, "%zu bytes still held",
                 server_memory(f.srv));
    close(other);
    free(blob);
    fixture_stop(&f);
}

static void two_connections(struct daemon_limits *l)
{
    l->max_connections = 2;
}

/* Turns the loop for `ms` milliseconds. */
static void run_for(struct fixture *f, uint64_t ms)
{
    uv_update_time(&f->loop);
    uint64_t end = uv_now(&f->loop) + ms;
    while (uv_now(&f->loop) < end) {
        uv_run(&f->loop, UV_RUN_NOWAIT);
        poll(NULL, 0, 5);
        uv_update_time(&f->loop);
    }
}

/* With every slot taken, a newcomer takes the slot of the connection idle the longest, but
 * not of one that watches a job (it waits for events, it is not idle): the watcher, idle
 * longer, keeps its slot. When no connection is idle the newcomer is refused. */
Test(server, a_newcomer_takes_the_slot_of_an_idle_connection_not_of_a_watcher)
{
    struct fixture f;
    char buf[4096];
    int watcher, idle, late, refused;
    fixture_start(&f, two_connections);
    watcher = client_connect(&f);
    client_line(watcher, "{\"jsonrpc\":\"2.0\",\"id\":1,\"method\":\"watch\"}\n");
    cr_assert_gt(client_read(&f, watcher, buf, sizeof buf, 1), 0);
    run_for(&f, 100);
    idle = client_connect(&f);
    client_line(idle, "{\"jsonrpc\":\"2.0\",\"id\":2,\"method\":\"ping\"}\n");
    cr_assert_gt(client_read(&f, idle, buf, sizeof buf, 1), 0);
    run_for(&f, 5200);
    late = client_connect(&f);
    cr_assert_gt(client_read(&f, idle, buf, sizeof buf, 1), 0, "no line for the idle one");
    expect_limit_error(buf, -1, "max_connections");
    cr_expect(strstr(buf, "was idle for 5 s and gives its slot") != NULL, "%s", buf);
    cr_expect_eq(client_read(&f, idle, buf, sizeof buf, 1), -1, "it must be closed");
    client_line(late, "{\"jsonrpc\":\"2.0\",\"id\":3,\"method\":\"ping\"}\n");
    cr_assert_gt(client_read(&f, late, buf, sizeof buf, 1), 0);
    cr_expect(strstr(buf, "\"id\":3") != NULL, "%s", buf);
    client_line(watcher, "{\"jsonrpc\":\"2.0\",\"id\":4,\"method\":\"ping\"}\n");
    cr_assert_gt(client_read(&f, watcher, buf, sizeof buf, 1), 0);
    cr_expect(strstr(buf, "\"id\":4") != NULL, "%s", buf);
    refused = client_connect(&f);
    cr_assert_gt(client_read(&f, refused, buf, sizeof buf, 1), 0);
    expect_limit_error(buf, -1, "max_connections");
    cr_expect(strstr(buf, "too many connections (limit 2)") != NULL, "%s", buf);
    close(idle);
    close(refused);
    close(late);
    close(watcher);
    fixture_stop(&f);
}

Test(server, shutdown_sends_every_connection_its_reason)
{
    struct fixture f;
    char buf[4096];
    int fd;
    fixture_start(&f, NULL);
    fd = client_connect(&f);
    client_line(fd, "{\"jsonrpc\":\"2.0\",\"id\":1,\"method\":\"ping\"}\n");
    cr_assert_gt(client_read(&f, fd, buf, sizeof buf, 1), 0);
    server_close(f.srv, on_closed, &f);
    cr_assert_gt(client_read(&f, fd, buf, sizeof buf, 1), 0);
    cr_expect(strstr(buf, "-32006") != NULL, "%s", buf);
    close(fd);
    for (int i = 0; i < 10000 && !f.closed; i++)
        uv_run(&f.loop, UV_RUN_ONCE);
    cr_assert(f.closed);
    server_free(f.srv);
    cr_expect_eq(uv_loop_close(&f.loop), 0);
    daemon_config_free(&f.cfg);
}
