/* test_worker_spare.c: the evaluation child forked ahead (adapters/worker_zygote.c) and the
 * pages it touches while parked (adapters/worker_prefault.c), through the real gmsh worker:
 * the same request gives the same mesh whichever child runs it (one forked at the load, the
 * learning ones, the ones that touched what was learned), a crash spoils nothing after it,
 * and no process outlives the worker or a dropped geometry. */
#include <criterion/criterion.h>
#include <dirent.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <sys/prctl.h>
#include <unistd.h>

#include "worker_client.h"

static struct worker_client wc;

static void start(const char *opt, const char *value)
{
    /* Anything a worker leaves behind is reparented to this process instead of init. */
    cr_assert_eq(prctl(PR_SET_CHILD_SUBREAPER, 1), 0);
    cr_assert_eq(worker_client_start_binary(&wc, "meshtune-worker-gmsh", opt, value), 0);
}

static json_t *mesh(const char *path, const char *params_json)
{
    json_error_t je;
    json_t *params = json_loads(params_json, 0, &je);
    cr_assert(params, "bad test params: %s", je.text);
    json_t *req = json_pack("{s:s, s:i, s:{s:s}, s:o, s:{s:f}}", "op", "mesh", "id", 1,
                            "geometry", "path", path, "params", params, "metric", "size", 0.1);
    json_t *a = worker_client_call(&wc, req);
    json_decref(req);
    cr_assert(a, "no answer from the worker");
    return a;
}

/* Every algorithm whose meshes depend on heap addresses or state (1, 2, 9), in turn, many
 * times: the first evaluations run in children that learn, the later ones in children that
 * touched what was learned, and one in every few crashes (algorithm 8) in between. */
Test(worker_spare, same_request_same_mesh_whichever_child_runs_it, .timeout = 240)
{
    start(NULL, NULL);
    const char *requests[] = {
        "{\"Mesh.Algorithm\": 1}",
        "{\"Mesh.Algorithm\": 2, \"Mesh.RecombineAll\": true}",
        "{\"Mesh.Algorithm\": 9, \"Mesh.MeshSizeFactor\": 0.7}",
    };
    enum { N = sizeof requests / sizeof requests[0], ROUNDS = 14 };
    char want[N][65];
    for (int r = 0; r < ROUNDS; r++) {
        for (int i = 0; i < N; i++) {
            json_t *a = mesh("data/fillet.geo", requests[i]);
            cr_assert_str_eq(answer_status(a), "ok", "%s, round %d: %s", requests[i], r,
                             answer_reason(a));
            const char *h = json_string_value(json_object_get(a, "mesh_sha256"));
            cr_assert(h && strlen(h) == 64);
            if (r == 0)
                memcpy(want[i], h, 65);
            else
                cr_expect_str_eq(h, want[i], "%s gave another mesh in round %d", requests[i],
                                 r);
            json_decref(a);
        }
        if (r % 4 == 1) {
            json_t *a = mesh("data/fillet.geo", "{\"Mesh.Algorithm\": 8}");
            cr_expect_str_eq(answer_status(a), "failed");
            cr_expect(strstr(answer_reason(a), "crashed"), "%s", answer_reason(a));
            json_decref(a);
        }
    }
    worker_client_stop(&wc);
}

/* The children of process `pid` (from /proc), at most `max`, alive or not. */
static int children_of(pid_t pid, pid_t *out, int max)
{
    char path[96];
    snprintf(path, sizeof path, "/proc/%d/task/%d/children", (int)pid, (int)pid);
    FILE *f = fopen(path, "r");
    int n = 0, c;
    while (f && n < max && fscanf(f, "%d", &c) == 1)
        out[n++] = c;
    if (f)
        fclose(f);
    return n;
}

/* 'Z' for a zombie, 0 when the process is gone. */
static char state_of(pid_t pid)
{
    char path[64], buf[512];
    snprintf(path, sizeof path, "/proc/%d/stat", (int)pid);
    FILE *f = fopen(path, "r");
    if (!f)
        return 0;
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    fclose(f);
    buf[n] = '\0';
    const char *p = strrchr(buf, ')');
    return p && p[1] == ' ' ? p[2] : '?';
}

/* The worker's geometry process (its only child) and that one's parked child: its only
 * child once the evaluation before it has been reaped. */
static void family(pid_t *zygote, pid_t *spare)
{
    pid_t kids[8];
    cr_assert_eq(children_of(wc.pid, kids, 8), 1, "the worker should have one geometry process");
    *zygote = kids[0];
    int n = 0;
    for (int i = 0; i < 500; i++) {
        n = children_of(*zygote, kids, 8);
        if (n == 1 && state_of(kids[0]) != 'Z')
            break;
        usleep(10000);
    }
    cr_assert_eq(n, 1, "the geometry process should have one child, its parked one");
    *spare = kids[0];
}

/* How many of processes a and b are still alive after a wait of up to 10 s (a loaded machine
 * is slow to deliver signals: the outcome, not the speed, is checked). The orphans reparented
 * to this process are reaped. */
static int still_alive(pid_t a, pid_t b)
{
    int alive = 0;
    for (int i = 0; i < 1000; i++) {
        char sa = state_of(a), sb = state_of(b);
        alive = (sa && sa != 'Z') + (sb && sb != 'Z');
        if (!alive)
            break;
        usleep(10000);
    }
    while (waitpid(-1, NULL, WNOHANG) > 0)
        ;
    return alive;
}

Test(worker_spare, nothing_outlives_a_killed_worker, .timeout = 60)
{
    start(NULL, NULL);
    json_t *a = mesh("data/fillet.geo", "{}");
    cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
    json_decref(a);
    pid_t zygote, spare;
    family(&zygote, &spare);
    kill(wc.pid, SIGKILL);
    int status;
    cr_assert_eq(waitpid(wc.pid, &status, 0), wc.pid);
    cr_expect_eq(still_alive(zygote, spare), 0, "the geometry process or its parked child "
                 "outlived the killed worker");
    fclose(wc.to);
    fclose(wc.from);
}

/* A geometry dropped from the cache (--cache 1, another geometry asked for) ends its process,
 * which ends and reaps its parked child itself: nothing is left to be reparented. The worker's
 * own exit does the same for the last one. */
Test(worker_spare, a_dropped_geometry_reaps_its_parked_child, .timeout = 60)
{
    start("--cache", "1");
    json_t *a = mesh("data/fillet.geo", "{}");
    cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
    json_decref(a);
    pid_t zygote, spare;
    family(&zygote, &spare);
    a = mesh("tests/data/plate_hole_occ.geo", "{}");
    cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
    json_decref(a);
    cr_expect_eq(state_of(zygote), 0, "the dropped geometry's process is still there");
    cr_expect_eq(state_of(spare), 0, "the dropped geometry's parked child is still there");
    cr_expect_eq(waitpid(-1, NULL, WNOHANG), 0, "a process was left to this one to reap");
    pid_t zygote2, spare2;
    family(&zygote2, &spare2);
    cr_expect_eq(worker_client_stop(&wc), 0);
    cr_expect_eq(state_of(zygote2), 0);
    cr_expect_eq(state_of(spare2), 0);
    cr_expect_eq(waitpid(-1, NULL, WNOHANG), -1, "a process was left to this one to reap");
}
