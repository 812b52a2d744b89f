/* test_worker_spare.c: the evaluation child forked ahead (adapters/worker_zygote.c), the
 * pages it touches while parked (adapters/worker_prefault.c) and the child kept to serve the
 * next reusable request, through the real gmsh worker: the same request gives the same mesh
 * whichever child runs it (one forked at the load, the learning ones, the ones that touched
 * what was learned, one that meshed other requests before), settings outside the reuse set
 * always get a fresh child, a crash or a timeout spoils nothing after it, and no process
 * outlives the worker or a dropped geometry. */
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

/* Meshes `path` with `params_json`; `extra_json` (NULL: none) adds fields to the request. */
static json_t *mesh_with(const char *path, const char *params_json, const char *extra_json)
{
    json_error_t je;
    json_t *params = json_loads(params_json, 0, &je);
    cr_assert(params, "bad test params: %s", je.text);
    json_t *req = json_pack("{s:s, s:i, s:{s:s}, s:o, s:{s:f}}", "op", "mesh", "id", 1,
                            "geometry", "path", path, "params", params, "metric", "size", 0.1);
    if (extra_json) {
        json_t *extra = json_loads(extra_json, 0, &je);
        cr_assert(extra, "bad test request: %s", je.text);
        json_object_update(req, extra);
        json_decref(extra);
    }
    json_t *a = worker_client_call(&wc, req);
    json_decref(req);
    cr_assert(a, "no answer from the worker");
    return a;
}

static json_t *mesh(const char *path, const char *params_json)
{
    return mesh_with(path, params_json, NULL);
}

/* How many evaluations the answering child had served before (adapters/PROTOCOL.md). */
static long long reused(json_t *a)
{
    json_t *r = json_object_get(a, "reused");
    cr_assert(json_is_integer(r), "the answer says nothing of its child: %s", answer_reason(a));
    return json_integer_value(r);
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

/* The reuse set (adapters/gmsh.c gmsh_reusable: algorithms 1, 2, 5, 6; recombination simple,
 * or Blossom left to surfaces that do not recombine) with the other settings varied, on a part
 * meshed from its boundary, one whose sizes come from mesh size fields, and one of the
 * optimizer's benchmark parts. */
static const char *const reuse_geometries[] = {"data/fillet.geo", "tests/data/plate_fields.geo",
                                               "bench/parts/holes.geo"};
static const char *const reuse_requests[] = {
    "{\"Mesh.Algorithm\": 1}",
    "{\"Mesh.Algorithm\": 1, \"Mesh.RecombineAll\": true, \"Mesh.RecombinationAlgorithm\": 0, "
    "\"Mesh.Smoothing\": 4}",
    "{\"Mesh.Algorithm\": 2, \"Mesh.MeshSizeFactor\": 0.8}",
    "{\"Mesh.Algorithm\": 2, \"Mesh.RecombineAll\": true, \"Mesh.RecombinationAlgorithm\": 0}",
    "{\"Mesh.Algorithm\": 5, \"Mesh.MeshSizeFromCurvature\": 8}",
    "{\"Mesh.Algorithm\": 5, \"Mesh.RecombineAll\": true, \"Mesh.RecombinationAlgorithm\": 2}",
    "{\"Mesh.Algorithm\": 6, \"Mesh.MeshSizeExtendFromBoundary\": false}",
    "{\"Mesh.Algorithm\": 6, \"Mesh.RecombineAll\": true, \"Mesh.Smoothing\": 0, "
    "\"Mesh.RecombinationAlgorithm\": 0, \"Mesh.MeshSizeFactor\": 1.3}",
};
/* Outside the set: always a fresh child, whatever ran before. */
static const char *const fresh_requests[] = {
    "{\"Mesh.Algorithm\": 9}",
    "{\"Mesh.Algorithm\": 7, \"Mesh.MeshSizeFactor\": 1.5}",
    "{\"Mesh.Algorithm\": 8}", /* crashes Gmsh 4.8.4 */
    "{\"Mesh.Algorithm\": 6, \"Mesh.RecombineAll\": true}", /* Blossom */
};
enum {
    NGEO = sizeof reuse_geometries / sizeof reuse_geometries[0],
    NREQ = sizeof reuse_requests / sizeof reuse_requests[0],
    NFRESH = sizeof fresh_requests / sizeof fresh_requests[0],
};

/* The meshes fresh children give: a worker that never reuses a child. */
static void fresh_meshes(char want[NGEO][NREQ][65])
{
    start("--fresh-children", NULL);
    for (int g = 0; g < NGEO; g++)
        for (int i = 0; i < NREQ; i++) {
            json_t *a = mesh(reuse_geometries[g], reuse_requests[i]);
            cr_assert_str_eq(answer_status(a), "ok", "%s %s: %s", reuse_geometries[g],
                             reuse_requests[i], answer_reason(a));
            cr_assert_eq(reused(a), 0, "--fresh-children reused a child");
            const char *h = json_string_value(json_object_get(a, "mesh_sha256"));
            cr_assert(h && strlen(h) == 64);
            memcpy(want[g][i], h, 65);
            json_decref(a);
        }
    cr_assert_eq(worker_client_stop(&wc), 0);
}

/* Every request of the reuse set gives, in a child that meshed other requests before (in an
 * order of its own each round, with requests outside the set, crashes and other geometries
 * in between), the mesh a fresh child gives it; requests outside the set and areas of a
 * model always get a fresh child. */
Test(worker_spare, reused_child_meshes_as_a_fresh_one, .timeout = 600)
{
    static char want[NGEO][NREQ][65];
    fresh_meshes(want);
    start(NULL, NULL);
    unsigned rng = 12345, served = 0;
    for (int round = 0; round < 4; round++) {
        for (int k = 0; k < NGEO * NREQ; k++) {
            rng = rng * 1103515245u + 12345u;
            int pick = (int)((rng >> 8) % (NGEO * NREQ)), g = pick / NREQ, i = pick % NREQ;
            json_t *a = mesh(reuse_geometries[g], reuse_requests[i]);
            cr_assert_str_eq(answer_status(a), "ok", "%s %s: %s", reuse_geometries[g],
                             reuse_requests[i], answer_reason(a));
            long long n = reused(a);
            served += n > 0;
            cr_expect_str_eq(json_string_value(json_object_get(a, "mesh_sha256")), want[g][i],
                             "%s %s, round %d: another mesh in a child that served %lld "
                             "before", reuse_geometries[g], reuse_requests[i], round, n);
            json_decref(a);
            if (k % 7 == 3) {
                const char *other = fresh_requests[(k / 7 + round) % NFRESH];
                a = mesh(reuse_geometries[g], other);
                cr_expect(strcmp(answer_status(a), "ok") || reused(a) == 0,
                          "%s got a child that meshed before", other);
                json_decref(a);
            }
        }
        /* One area of the fillet, with settings of the set: cut from the model in a child of
         * its own. */
        json_t *a = mesh_with("data/fillet.geo", reuse_requests[7],
                              "{\"area\": {\"surface\": 1, \"curves\": []}}");
        cr_assert_str_eq(answer_status(a), "ok", "area: %s", answer_reason(a));
        cr_expect_eq(reused(a), 0, "an area of a model got a child that meshed before");
        json_decref(a);
    }
    cr_expect_gt(served, NGEO * NREQ, "children were hardly reused (%u times)", served);
    /* A geometry meshed while it loads: each evaluation meshes over the load's mesh, in a
     * fresh child. */
    for (int i = 0; i < 6; i++) {
        json_t *a = mesh("tests/data/plate_premeshed.geo", reuse_requests[2 * (i % 4)]);
        cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
        cr_expect_eq(reused(a), 0, "a child that cleared the load's mesh served again");
        json_decref(a);
    }
    worker_client_stop(&wc);
}

/* A child that served requests is ended by a timeout like any other; the next request of the
 * set gets a fresh child and the same mesh as before. */
Test(worker_spare, a_reused_child_that_times_out_is_not_reused, .timeout = 240)
{
    start(NULL, NULL);
    const char *req = reuse_requests[6];
    char want[65] = "";
    long long n = 0;
    for (int i = 0; i < 8 && n < 2; i++) { /* past the learning children, into a warm one */
        json_t *a = mesh("data/fillet.geo", req);
        cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
        n = reused(a);
        if (!want[0])
            memcpy(want, json_string_value(json_object_get(a, "mesh_sha256")), 65);
        json_decref(a);
        /* Time for its reset: the next request finds it ready, so the class keeps one warm
         * child (a second one comes only for a request that finds the first resetting). */
        usleep(100000);
    }
    cr_assert_geq(n, 2, "no child served several requests");
    /* A fine mesh that cannot finish in 1 ms, in the warm child. */
    json_t *a = mesh_with("data/fillet.geo", "{\"Mesh.Algorithm\": 6, \"Mesh.MeshSizeFactor\": 0.05}",
                          "{\"timeout_ms\": 1}");
    cr_assert_str_eq(answer_status(a), "failed");
    cr_expect(strstr(answer_reason(a), "timeout"), "%s", answer_reason(a));
    json_decref(a);
    a = mesh("data/fillet.geo", req);
    cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
    cr_expect_eq(reused(a), 0, "the child that timed out served again");
    cr_expect_str_eq(json_string_value(json_object_get(a, "mesh_sha256")), want);
    json_decref(a);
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

/* The worker's geometry processes, leaving out the one started ahead (named so once it has a
 * geometry: adapters/worker_zygote.c); with `ahead`, only that one. */
static int geometry_processes_of(pid_t worker, pid_t *out, int max, int ahead)
{
    pid_t kids[16];
    int n = children_of(worker, kids, 16), k = 0;
    for (int i = 0; i < n && k < max; i++) {
        char path[64], comm[32] = "";
        snprintf(path, sizeof path, "/proc/%d/comm", (int)kids[i]);
        FILE *f = fopen(path, "r");
        if (f && fgets(comm, sizeof comm, f))
            comm[strcspn(comm, "\n")] = '\0';
        if (f)
            fclose(f);
        if ((strcmp(comm, "mt-geometry") != 0) == ahead)
            out[k++] = kids[i];
    }
    return k;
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
    cr_assert_eq(geometry_processes_of(wc.pid, kids, 8, 0), 1,
                 "the worker should have one geometry process");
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

/* The worker starts a geometry process ahead (its exec and the mesher's start-up are most of
 * a load on a small geometry): the next geometry is loaded by that very process, and another
 * one is started ahead for the geometry after it. */
Test(worker_spare, the_next_geometry_takes_the_process_started_ahead, .timeout = 120)
{
    start(NULL, NULL);
    pid_t ahead = 0, now[4], again = 0;
    for (int i = 0; i < 1000 && geometry_processes_of(wc.pid, &ahead, 1, 1) < 1; i++)
        usleep(10000);
    cr_assert_gt(ahead, 0, "no geometry process started ahead of the first request");
    json_t *a = mesh("data/fillet.geo", "{}");
    cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
    json_decref(a);
    cr_assert_eq(geometry_processes_of(wc.pid, now, 4, 0), 1);
    cr_expect_eq(now[0], ahead, "the geometry was loaded by a process started for it");
    for (int i = 0; i < 1000 && geometry_processes_of(wc.pid, &again, 1, 1) < 1; i++)
        usleep(10000);
    cr_expect(again > 0 && again != ahead, "no new geometry process started ahead");
    cr_expect_eq(worker_client_stop(&wc), 0);
    cr_expect_eq(still_alive(again, again), 0, "the geometry process started ahead outlived "
                 "the worker");
}

Test(worker_spare, nothing_outlives_a_killed_worker, .timeout = 60)
{
    start(NULL, NULL);
    json_t *a = mesh("data/fillet.geo", "{}");
    cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
    json_decref(a);
    pid_t zygote, spare, ahead = 0;
    family(&zygote, &spare);
    for (int i = 0; i < 500 && geometry_processes_of(wc.pid, &ahead, 1, 1) < 1; i++)
        usleep(10000);
    cr_assert_gt(ahead, 0, "no geometry process started ahead");
    kill(wc.pid, SIGKILL);
    int status;
    cr_assert_eq(waitpid(wc.pid, &status, 0), wc.pid);
    cr_expect_eq(still_alive(zygote, spare), 0, "the geometry process or its parked child "
                 "outlived the killed worker");
    cr_expect_eq(still_alive(ahead, ahead), 0, "the geometry process started ahead outlived "
                 "the killed worker");
    fclose(wc.to);
    fclose(wc.from);
}

/* Likewise the child kept to serve the next request (beside the parked one): killed with
 * the worker, ended and reaped with a dropped geometry. */
Test(worker_spare, nothing_outlives_the_worker_or_geometry_of_a_reused_child, .timeout = 120)
{
    for (int killed = 0; killed < 2; killed++) {
        start("--cache", "1");
        long long n = 0;
        for (int i = 0; i < 8 && n < 1; i++) {
            json_t *a = mesh("data/fillet.geo", "{}");
            cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
            n = reused(a);
            json_decref(a);
        }
        cr_assert_geq(n, 1, "no child served several requests");
        pid_t kids[8], zygote;
        cr_assert_eq(geometry_processes_of(wc.pid, kids, 8, 0), 1);
        zygote = kids[0];
        int nk = 0;
        /* The answered learner may still be there; the warm children are one or two. */
        for (int i = 0; i < 500 && nk != 2 && nk != 3; i++) {
            nk = children_of(zygote, kids, 8);
            usleep(10000);
        }
        cr_assert(nk == 2 || nk == 3, "the geometry process should have its parked child and "
                  "one or two warm ones, not %d children", nk);
        if (nk == 2)
            kids[2] = kids[1];
        pid_t ahead = 0;
        for (int i = 0; i < 500 && geometry_processes_of(wc.pid, &ahead, 1, 1) < 1; i++)
            usleep(10000);
        if (killed) {
            kill(wc.pid, SIGKILL);
            int status;
            cr_assert_eq(waitpid(wc.pid, &status, 0), wc.pid);
            fclose(wc.to);
            fclose(wc.from);
        } else {
            json_t *a = mesh("tests/data/plate_hole_occ.geo", "{}"); /* drops the fillet */
            cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
            json_decref(a);
            cr_expect_eq(state_of(zygote), 0, "the dropped geometry's process is still there");
            cr_expect_eq(worker_client_stop(&wc), 0);
        }
        cr_expect_eq(still_alive(kids[0], kids[1]) + still_alive(kids[2], zygote) +
                         still_alive(ahead, ahead), 0,
                     "a child outlived the %s", killed ? "killed worker" : "dropped geometry");
        cr_expect_eq(waitpid(-1, NULL, WNOHANG), -1, "a process was left to this one to reap");
    }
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

/* output.if_below (adapters/PROTOCOL.md): a mesh that scores above the bound is not written
 * (the daemon keeps only a new best), the answer says so and is otherwise the same; one below
 * it is written as before. */
Test(worker_spare, a_mesh_scoring_above_if_below_is_not_written, .timeout = 120)
{
    start(NULL, NULL);
    char path[] = "/tmp/mt-spare-below-XXXXXX";
    int fd = mkstemp(path);
    cr_assert(fd >= 0);
    close(fd);
    const char *params = "{\"Mesh.Algorithm\": 6}";
    char extra[256];
    snprintf(extra, sizeof extra, "{\"output\": {\"path\": \"%s\"}}", path);
    json_t *a = mesh_with("data/fillet.geo", params, extra);
    cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
    double total = json_number_value(json_object_get(json_object_get(a, "score"), "total"));
    char want[65];
    snprintf(want, sizeof want, "%s", json_string_value(json_object_get(a, "mesh_sha256")));
    cr_expect(!json_object_get(a, "mesh_written"));
    cr_expect(access(path, F_OK) == 0);
    json_decref(a);
    /* A bound just under its score: the same mesh, not written. */
    unlink(path);
    snprintf(extra, sizeof extra, "{\"output\": {\"path\": \"%s\", \"if_below\": %.17g}}",
             path, total - 1e-6 * (1 + total));
    a = mesh_with("data/fillet.geo", params, extra);
    cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
    cr_expect_str_eq(json_string_value(json_object_get(a, "mesh_sha256")), want);
    cr_expect(access(path, F_OK) != 0, "a mesh above the bound was written");
    cr_expect(json_is_false(json_object_get(a, "mesh_written")));
    cr_expect(!json_object_get(a, "mesh_file"));
    json_decref(a);
    /* Below the bound: written, and the answer names the file. */
    unlink(path);
    snprintf(extra, sizeof extra, "{\"output\": {\"path\": \"%s\", \"if_below\": %.17g}}", path,
             total + 1);
    a = mesh_with("data/fillet.geo", params, extra);
    cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
    cr_expect(access(path, F_OK) == 0, "a mesh below the bound was not written");
    cr_expect_str_eq(json_string_value(json_object_get(a, "mesh_file")), path);
    cr_expect(!json_object_get(a, "mesh_written"));
    json_decref(a);
    /* Not a number: refused. */
    snprintf(extra, sizeof extra, "{\"output\": {\"path\": \"%s\", \"if_below\": \"low\"}}", path);
    a = mesh_with("data/fillet.geo", params, extra);
    cr_expect_str_eq(answer_status(a), "failed");
    cr_expect(strstr(answer_reason(a), "if_below"), "%s", answer_reason(a));
    json_decref(a);
    unlink(path);
    worker_client_stop(&wc);
}

/* Requests that come back to back, as the daemon sends them (the next one queued behind the one
 * in flight): the child that just answered is still resetting when the next comes, so a
 * second warm child serves the class in turn (adapters/worker_zygote.c, WARM_MAX), and every
 * mesh is the one a fresh child makes. */
Test(worker_spare, back_to_back_requests_are_served_by_two_warm_children, .timeout = 240)
{
    start(NULL, NULL);
    const char *req = "{\"op\": \"mesh\", \"geometry\": {\"path\": \"data/fillet.geo\"}, "
                      "\"params\": {\"Mesh.Algorithm\": 6}, \"metric\": {\"size\": 0.1}}";
    char want[65] = "";
    long long most = 0;
    for (int round = 0; round < 12; round++) {
        /* Two at a time: the second is in the worker's input as it answers the first. */
        worker_client_send_raw(&wc, req);
        worker_client_send_raw(&wc, req);
        for (int k = 0; k < 2; k++) {
            json_t *a = worker_client_read(&wc);
            cr_assert(a, "no answer from the worker");
            cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
            const char *h = json_string_value(json_object_get(a, "mesh_sha256"));
            if (!want[0])
                snprintf(want, sizeof want, "%s", h);
            cr_expect_str_eq(h, want, "round %d: another mesh in a child that served %lld "
                             "before", round, reused(a));
            if (reused(a) > most)
                most = reused(a);
            json_decref(a);
        }
    }
    cr_assert_geq(most, 2, "no child served several requests");
    pid_t kids[8], zygote;
    cr_assert_eq(geometry_processes_of(wc.pid, &zygote, 1, 0), 1);
    int nk = 0;
    for (int i = 0; i < 300 && nk != 3; i++) { /* the parked child and two warm ones */
        nk = children_of(zygote, kids, 8);
        usleep(10000);
    }
    cr_expect_eq(nk, 3, "the geometry process has %d children, not its parked and two warm "
                 "ones", nk);
    worker_client_stop(&wc);
}
