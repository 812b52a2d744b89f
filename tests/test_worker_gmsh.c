/* test_worker_gmsh.c: the real meshtune-worker-gmsh driven through its pipes (adapters/worker*.c,
 * adapters/gmsh.c): describe, known statistics, determinism, crash, timeout, memory limit, bad
 * files, the .geo refusals and the relative-size and validation rules of PROTOCOL.md. */
#include <criterion/criterion.h>
#include <gmshc.h>
#include <math.h>
#include <sys/stat.h>

#include "../mesh/msh.h"
#include "../util/sha256.h"
#include "worker_client.h"

static struct worker_client wc;

static void start_gmsh_worker(void)
{
    /* the Algorithm=8 test needs the worker to see the mesher's real SIGSEGV */
    cr_assert_eq(worker_client_start_binary(&wc, "meshtune-worker-gmsh", NULL, NULL), 0);
}

static void stop_gmsh_worker(void)
{
    int status = worker_client_stop(&wc);
    cr_expect(WIFEXITED(status) && WEXITSTATUS(status) == 0, "worker exit status %d", status);
}

TestSuite(worker_gmsh, .init = start_gmsh_worker, .fini = stop_gmsh_worker, .timeout = 120);

static json_t *mesh_request(const char *path, const char *params_json, double size)
{
    json_error_t je;
    json_t *params = json_loads(params_json ? params_json : "{}", 0, &je);
    cr_assert(params, "bad test params: %s", je.text);
    json_t *req = json_pack("{s:s, s:i, s:{s:s}, s:o}", "op", "mesh", "id", 1, "geometry", "path",
                            path, "params", params);
    if (size > 0)
        json_object_set_new(req, "metric", json_pack("{s:f}", "size", size));
    return req;
}

static json_t *mesh_call(const char *path, const char *params_json, double size)
{
    json_t *req = mesh_request(path, params_json, size);
    json_t *a = worker_client_call(&wc, req);
    json_decref(req);
    cr_assert(a, "no answer from the worker");
    return a;
}

static double stat_num(json_t *a, const char *key)
{
    return json_number_value(json_object_get(json_object_get(a, "stats"), key));
}

Test(worker_gmsh, describe_lists_gmsh_defaults)
{
    json_t *req = json_pack("{s:s, s:s}", "op", "describe", "id", "d1");
    json_t *a = worker_client_call(&wc, req);
    cr_assert_str_eq(answer_status(a), "ok");
    cr_expect_str_eq(json_string_value(json_object_get(a, "adapter")), "gmsh");
    cr_expect_str_eq(json_string_value(json_object_get(a, "version")), "4.8.4");
    cr_expect_str_eq(json_string_value(json_object_get(a, "id")), "d1");

    /* Every default must be the library's own, read here straight from libgmsh. */
    int ierr;
    gmshInitialize(0, NULL, 0, &ierr);
    json_t *params = json_object_get(a, "parameters");
    cr_assert(json_array_size(params) >= 11);
    size_t i;
    json_t *p;
    json_array_foreach(params, i, p) {
        const char *name = json_string_value(json_object_get(p, "name"));
        json_t *def = json_object_get(p, "default");
        double mine = json_is_boolean(def) ? json_is_true(def) : json_number_value(def);
        double lib = NAN;
        gmshOptionGetNumber(name, &lib, &ierr);
        cr_expect_eq(ierr, 0, "%s is not a Gmsh option", name);
        cr_expect_eq(mine, lib, "%s: default %g, Gmsh says %g", name, mine, lib);
    }
    gmshFinalize(&ierr);

    /* Algorithm 8 is accepted but stays out of the search space. */
    json_array_foreach(params, i, p) {
        if (strcmp(json_string_value(json_object_get(p, "name")), "Mesh.Algorithm"))
            continue;
        json_t *vals = json_object_get(p, "values"), *v;
        size_t k;
        json_array_foreach(vals, k, v) cr_expect_neq(json_integer_value(v), 8);
        cr_expect_eq(json_integer_value(json_array_get(json_object_get(p, "also_accepted"), 0)),
                     8);
    }
    json_decref(a);
    json_decref(req);
}

/* The start designs describe lists (what a guided job seeds after the defaults), each of them
 * a set the worker meshes; a space narrowed by the operator leaves out the starts it refuses
 * and keeps the others. */
static size_t describe_starts(struct worker_client *c, json_t **starts)
{
    json_t *req = json_pack("{s:s}", "op", "describe");
    json_t *a = worker_client_call(c, req);
    json_decref(req);
    cr_assert_str_eq(answer_status(a), "ok");
    *starts = json_incref(json_object_get(a, "starts"));
    json_decref(a);
    return json_array_size(*starts);
}

Test(worker_gmsh, describe_lists_the_start_designs_the_space_takes)
{
    struct worker_client narrowed;
    json_t *starts, *s, *fewer;
    size_t i;

    cr_assert_eq(describe_starts(&wc, &starts), 4);
    json_array_foreach(starts, i, s) {
        cr_expect_eq(json_integer_value(json_object_get(s, "Mesh.Algorithm")), 9, "start %zu", i);
        cr_expect_gt(json_number_value(json_object_get(json_object_get(s, "Mesh.MeshSizeMax"),
                                                       "relative")), 0, "start %zu", i);
        /* a set the worker takes: sizes relative to a target size of 0.2 */
        char *text = json_dumps(s, 0);
        json_t *a = mesh_call("tests/data/square_quad.geo", text, 0.2);
        cr_expect_str_eq(answer_status(a), "ok", "start %zu: %s", i, answer_reason(a));
        json_decref(a);
        free(text);
    }
    /* the first and the third start smooth 6 and 9 times, the others 3 times and once */
    cr_assert_eq(worker_client_start_binary(&narrowed, "meshtune-worker-gmsh", "--space",
                                            "{\"Mesh.Smoothing\": {\"max\": 5}}"), 0);
    cr_expect_eq(describe_starts(&narrowed, &fewer), 2);
    cr_expect(json_equal(json_array_get(fewer, 0), json_array_get(starts, 1)));
    cr_expect(json_equal(json_array_get(fewer, 1), json_array_get(starts, 3)));
    json_decref(fewer);
    worker_client_stop(&narrowed);
    cr_assert_eq(worker_client_start_binary(&narrowed, "meshtune-worker-gmsh", "--space",
                                            "{\"Mesh.Algorithm\": {\"values\": [1, 2, 5, 6]}}"),
                 0);
    cr_expect_eq(describe_starts(&narrowed, &fewer), 0);
    json_decref(fewer);
    worker_client_stop(&narrowed);
    json_decref(starts);
}

/* The formats describe names are the ones the worker loads, and only those: the daemon takes
 * them from here (a .msh is a mesh, which Gmsh's merge would read without a surface to mesh). */
Test(worker_gmsh, describe_names_the_formats_it_loads_and_the_script_check)
{
    json_t *req = json_pack("{s:s}", "op", "describe");
    json_t *a = worker_client_call(&wc, req);
    cr_assert_str_eq(answer_status(a), "ok");
    static const char *const want[] = {"geo", "step", "stp", "brep", "iges", "igs"};
    json_t *formats = json_object_get(a, "formats");
    cr_assert_eq(json_array_size(formats), sizeof want / sizeof want[0]);
    for (size_t i = 0; i < sizeof want / sizeof want[0]; i++)
        cr_expect_str_eq(json_string_value(json_array_get(formats, i)), want[i]);
    cr_expect_str_eq(json_string_value(json_object_get(a, "script_check")), "geo");
    json_decref(a);
    json_decref(req);

    a = mesh_call("data/fillet-default.msh", NULL, 0);
    cr_expect_str_eq(answer_status(a), "failed");
    cr_expect(strstr(answer_reason(a), "data/fillet-default.msh: unsupported geometry format: "
                     "the gmsh adapter reads only .geo, .step, .stp, .brep, .iges, .igs"),
              "%s", answer_reason(a));
    cr_expect_str_eq(json_string_value(json_object_get(a, "cause")), "geometry");
    json_decref(a);
}

Test(worker_gmsh, structured_square_has_known_stats)
{
    json_t *a = mesh_call("tests/data/square_quad.geo", NULL, 0.1);
    cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
    cr_expect_eq(stat_num(a, "nodes"), 121);
    cr_expect_eq(stat_num(a, "quads"), 100);
    cr_expect_eq(stat_num(a, "triangles"), 0);
    cr_expect_eq(stat_num(a, "inverted"), 0);
    cr_expect_eq(stat_num(a, "interior4"), 81);
    cr_expect_eq(stat_num(a, "boundary2"), 36);
    cr_expect_float_eq(stat_num(a, "area"), 1.0, 1e-9);
    cr_expect_float_eq(stat_num(a, "aspect_ratio_mean"), 1.0, 1e-6);
    cr_expect_float_eq(stat_num(a, "corner_angle_excess_mean"), 0.0, 1e-6);
    json_t *score = json_object_get(a, "score");
    cr_expect_float_eq(json_number_value(json_object_get(score, "element_quality")), 0, 1e-6);
    cr_expect_float_eq(json_number_value(json_object_get(score, "pattern")), 1 - 117.0 / 121,
                       1e-12);
    cr_expect_float_eq(json_number_value(json_object_get(score, "element_count")), 1.0, 1e-9);
    cr_expect(json_number_value(json_object_get(a, "mesh_ms")) > 0);
    cr_expect(json_is_number(json_object_get(a, "score_ms")));
    json_decref(a);
}

static char *stats_text(json_t *a)
{
    return json_dumps(json_object_get(a, "stats"), JSON_SORT_KEYS | JSON_REAL_PRECISION(17));
}

static void expect_same_twice(const char *path, const char *params)
{
    json_t *a = mesh_call(path, params, 0.1), *b = mesh_call(path, params, 0.1);
    cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
    cr_assert_str_eq(answer_status(b), "ok", "%s", answer_reason(b));
    char *sa = stats_text(a), *sb = stats_text(b);
    cr_expect_str_eq(sa, sb, "%s %s gave two meshes", path, params);
    free(sa);
    free(sb);
    json_decref(a);
    json_decref(b);
}

Test(worker_gmsh, same_request_same_mesh)
{
    expect_same_twice("data/fillet.geo", NULL);
    expect_same_twice("data/fillet.geo", "{\"Mesh.RecombineAll\": true}");
    /* Algorithm 9 differs between runs inside one process; the fork per evaluation makes it
     * repeatable. */
    expect_same_twice("data/fillet.geo", "{\"Mesh.Algorithm\": 9, \"Mesh.RecombineAll\": true}");
}

/* The zygote forks each evaluation child ahead, while the previous evaluation runs: the first
 * request of a geometry gets a child forked on demand, the later ones a pre-forked child. Both
 * are forks of the same frozen image, so algorithm 9, whose mesh depends on heap addresses,
 * gives one mesh every time, also after other requests and a crashed evaluation in between. */
Test(worker_gmsh, algorithm_9_same_mesh_through_pre_forked_children)
{
    const char *p9 = "{\"Mesh.Algorithm\": 9, \"Mesh.MeshSizeFactor\": 0.7}";
    json_t *first = mesh_call("data/fillet.geo", p9, 0.1);
    cr_assert_str_eq(answer_status(first), "ok", "%s", answer_reason(first));
    const char *want = json_string_value(json_object_get(first, "mesh_sha256"));
    const char *between[] = {NULL, "{\"Mesh.RecombineAll\": true}", "{\"Mesh.Algorithm\": 8}",
                             NULL, "{\"Mesh.MeshSizeFactor\": 0.5}"};
    for (size_t i = 0; i < sizeof between / sizeof between[0]; i++) {
        json_t *a = mesh_call("data/fillet.geo", p9, 0.1);
        cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
        cr_expect_str_eq(json_string_value(json_object_get(a, "mesh_sha256")), want,
                         "evaluation %zu of the same algorithm-9 request gave another mesh", i + 2);
        json_decref(a);
        if (between[i])
            json_decref(mesh_call("data/fillet.geo", between[i], 0.1));
    }
    json_decref(first);
}

/* Each geometry process is a fresh image of the worker's program (adapters/PROTOCOL.md,
 * "Process model and determinism"), so even algorithm 9, whose mesh depends on heap addresses,
 * gives the same mesh in another worker whatever that worker did before. */
Test(worker_gmsh, algorithm_9_same_mesh_in_another_worker_after_other_geometries)
{
    const char *p9 = "{\"Mesh.Algorithm\": 9, \"Mesh.MeshSizeFactor\": 0.7}";
    json_t *a = mesh_call("data/fillet.geo", p9, 0.1);
    cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));

    struct worker_client w2;
    char bin[512];
    char *argv[] = {(char *)worker_client_bin("meshtune-worker-gmsh", bin, sizeof bin), "--cache",
                    "1", NULL};
    cr_assert_eq(worker_client_start(&w2, argv), 0);
    const char *before[] = {"tests/data/plate_hole_occ.geo", "tests/data/square_quad.geo",
                            "tests/data/plate_hole_occ.geo"};
    for (size_t i = 0; i < sizeof before / sizeof before[0]; i++) {
        json_t *req = mesh_request(before[i], "{\"Mesh.MeshSizeFactor\": 0.8}", 0.1);
        json_decref(worker_client_call(&w2, req));
        json_decref(req);
    }
    json_t *req = mesh_request("data/fillet.geo", p9, 0.1);
    json_t *b = worker_client_call(&w2, req);
    json_decref(req);
    worker_client_stop(&w2);
    cr_assert_str_eq(answer_status(b), "ok", "%s", answer_reason(b));
    cr_expect_str_eq(json_string_value(json_object_get(a, "mesh_sha256")),
                     json_string_value(json_object_get(b, "mesh_sha256")));
    json_decref(a);
    json_decref(b);
}

/* A request must not depend on the one before: a recombined mesh in between changes nothing. */
Test(worker_gmsh, requests_do_not_leak_into_each_other)
{
    json_t *a = mesh_call("data/fillet.geo", NULL, 0.1);
    json_decref(mesh_call("data/fillet.geo", "{\"Mesh.RecombineAll\": true, "
                                             "\"Mesh.MeshSizeFactor\": 0.5}", 0.1));
    json_decref(mesh_call("tests/data/plate_hole_occ.geo", NULL, 0.1));
    json_t *b = mesh_call("data/fillet.geo", NULL, 0.1);
    char *sa = stats_text(a), *sb = stats_text(b);
    cr_expect_str_eq(sa, sb);
    cr_expect_eq(stat_num(b, "quads"), 0);
    free(sa);
    free(sb);
    json_decref(a);
    json_decref(b);
}

Test(worker_gmsh, algorithm_8_crash_is_one_failed_evaluation)
{
    json_t *a = mesh_call("data/fillet.geo", "{\"Mesh.Algorithm\": 8}", 0.1);
    cr_expect_str_eq(answer_status(a), "failed");
    cr_expect_str_eq(answer_reason(a), "mesher crashed: SIGSEGV");
    json_decref(a);
    json_t *b = mesh_call("data/fillet.geo", NULL, 0.1);
    cr_expect_str_eq(answer_status(b), "ok", "worker did not keep serving: %s", answer_reason(b));
    json_decref(b);
}

/* MeshSizeMax 0.002 on the fillet means about a million triangles: seconds of work. */
Test(worker_gmsh, timeout_kills_the_evaluation_not_the_worker)
{
    json_t *req = mesh_request("data/fillet.geo", "{\"Mesh.MeshSizeMax\": 0.002}", 0.1);
    json_object_set_new(req, "timeout_ms", json_integer(300));
    json_t *a = worker_client_call(&wc, req);
    cr_expect_str_eq(answer_status(a), "failed");
    cr_expect_str_eq(answer_reason(a), "timeout after 0.3 s");
    /* The worker reports what the evaluation got; the cause follows from it (the machine may
     * be loaded, so either cause can be right, but never one that contradicts the numbers). */
    json_t *cpu = json_object_get(a, "cpu_ms"), *wall = json_object_get(a, "wall_ms");
    cr_assert(json_is_integer(cpu) && json_is_integer(wall), "no cpu_ms/wall_ms");
    cr_expect_geq(json_integer_value(wall), 300);
    cr_expect_leq(json_integer_value(cpu), json_integer_value(wall) + 50);
    cr_expect_str_eq(json_string_value(json_object_get(a, "cause")),
                     json_integer_value(cpu) < 150 ? "environment" : "parameters");
    json_decref(a);
    json_decref(req);
    json_t *b = mesh_call("data/fillet.geo", NULL, 0.1);
    cr_expect_str_eq(answer_status(b), "ok", "%s", answer_reason(b));
    json_decref(b);
}

/* The worker goes on meshing after an evaluation that failed. */
static void expect_the_worker_goes_on(void)
{
    json_t *b = mesh_call("data/fillet.geo", NULL, 0.1);
    cr_expect_str_eq(answer_status(b), "ok", "%s", answer_reason(b));
    json_decref(b);
}

/* The answer to meshing `path` with `params` under a memory limit of `mib` MiB. The outcome is
 * the memory limit however slow the machine is (a sanitizer build under load took over a
 * minute to get there): the timeout is only a backstop. */
static json_t *call_under_memory_limit(const char *path, const char *params, int mib)
{
    json_t *req = mesh_request(path, params, 0.1);
    json_object_set_new(req, "memory_limit", json_integer((json_int_t)mib << 20));
    json_object_set_new(req, "timeout_ms", json_integer(600000));
    json_t *a = worker_client_call(&wc, req);
    json_decref(req);
    return a;
}

Test(worker_gmsh, memory_limit_fails_the_evaluation)
{
    json_t *a = call_under_memory_limit("data/fillet.geo", "{\"Mesh.MeshSizeMax\": 0.002}", 64);
    cr_expect_str_eq(answer_status(a), "failed");
    cr_expect(strstr(answer_reason(a), "memory limit exceeded (64 MiB)") != NULL, "reason: %s",
              answer_reason(a));
    const char *once = strstr(answer_reason(a), "memory limit exceeded");
    cr_expect(once && !strstr(once + 1, "memory limit exceeded"), "said twice: %s",
              answer_reason(a));
    json_decref(a);
    expect_the_worker_goes_on();
}

/* Under AddressSanitizer its allocator stands in for the C++ runtime's operator new and ends
 * the process itself when an allocation fails ("exited with status 1"): the path the next test
 * checks is not there. */
#ifdef __SANITIZE_ADDRESS__
#define UNDER_ASAN 1
#else
#define UNDER_ASAN 0
#endif

/* An allocation refused whole leaves no trace in the peak resident memory: the child itself
 * says it ran out of memory, naming the limit, rather than "mesher crashed: SIGABRT". */
Test(worker_gmsh, an_allocation_refused_under_the_limit_is_out_of_memory, .disabled = UNDER_ASAN)
{
    json_t *a = call_under_memory_limit("tests/data/huge_curve.geo", NULL, 256);
    cr_expect_str_eq(answer_status(a), "failed");
    cr_expect(strstr(answer_reason(a), "out of memory: the mesher could not allocate within "
                                       "the worker's memory limit of 256 MiB") != NULL,
              "reason: %s", answer_reason(a));
    cr_expect_str_eq(json_string_value(json_object_get(a, "cause")), "parameters");
    json_decref(a);
    expect_the_worker_goes_on();
}

static const char *cause_of(json_t *a)
{
    return json_string_value(json_object_get(a, "cause"));
}

/* Every failed answer says whose fault it is (PROTOCOL.md, "Failure causes"). */
Test(worker_gmsh, failures_carry_their_cause)
{
    json_t *a = mesh_call("data/fillet.geo", "{\"Mesh.Smoothing\": 99}", 0.1);
    cr_expect_str_eq(cause_of(a), "parameters", "%s", answer_reason(a));
    json_decref(a);
    a = mesh_call("data/fillet.geo", "{\"Mesh.Algorithm\": 8}", 0.1);
    cr_expect_str_eq(cause_of(a), "parameters", "%s", answer_reason(a));
    json_decref(a);
    a = mesh_call("tests/data/garbage.step", NULL, 0);
    cr_expect_str_eq(cause_of(a), "geometry", "%s", answer_reason(a));
    json_decref(a);
    a = mesh_call("tests/data/no-such-file.brep", NULL, 0);
    cr_expect_str_eq(cause_of(a), "geometry", "%s", answer_reason(a));
    json_decref(a);
    /* A mesh that cannot be written where the request asked: the machine's trouble. */
    json_t *req = mesh_request("tests/data/square_quad.geo", NULL, 0);
    json_object_set_new(req, "output", json_pack("{s:s}", "path", "/nonexistent/dir/out.msh"));
    a = worker_client_call(&wc, req);
    cr_expect_str_eq(answer_status(a), "failed");
    cr_expect(strstr(answer_reason(a), "cannot write the mesh: /nonexistent/dir/out.msh") != NULL,
              "%s", answer_reason(a));
    cr_expect_str_eq(cause_of(a), "environment", "%s", answer_reason(a));
    json_decref(a);
    json_decref(req);
    a = mesh_call("tests/data/square_quad.geo", NULL, 0);
    cr_expect_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
    cr_expect_null(json_object_get(a, "cause"));
    json_decref(a);
}

static const char *sha_of(json_t *a)
{
    const char *h = json_string_value(json_object_get(a, "mesh_sha256"));
    cr_assert(sha256_is_hex(h), "mesh_sha256 missing or malformed: %s", h ? h : "(none)");
    return h;
}

/* mesh_sha256 names the mesh, not the request: the transfinite square ignores the size factor,
 * so two parameter sets give one mesh and one hash; the fillet's mesh changes with it. */
Test(worker_gmsh, mesh_sha256_names_the_mesh)
{
    json_t *a = mesh_call("tests/data/square_quad.geo", NULL, 0);
    json_t *b = mesh_call("tests/data/square_quad.geo", "{\"Mesh.MeshSizeFactor\": 2}", 0);
    json_t *c = mesh_call("data/fillet.geo", NULL, 0.1);
    json_t *d = mesh_call("data/fillet.geo", "{\"Mesh.MeshSizeFactor\": 0.5}", 0.1);
    json_t *e = mesh_call("data/fillet.geo", NULL, 0.1);
    cr_assert_str_eq(answer_status(b), "ok", "%s", answer_reason(b));
    cr_assert_eq(stat_num(a, "quads"), stat_num(b, "quads"));
    cr_expect_str_eq(sha_of(a), sha_of(b));
    cr_expect_str_neq(sha_of(c), sha_of(d));
    cr_expect_str_eq(sha_of(c), sha_of(e));
    cr_expect_str_neq(sha_of(a), sha_of(c));
    json_decref(a);
    json_decref(b);
    json_decref(c);
    json_decref(d);
    json_decref(e);
}

Test(worker_gmsh, bad_geometry_files_have_clear_errors)
{
    json_t *a = mesh_call("tests/data/garbage.step", NULL, 0);
    cr_expect_str_eq(answer_status(a), "failed");
    cr_expect(strstr(answer_reason(a), "tests/data/garbage.step") != NULL, "%s",
              answer_reason(a));
    json_decref(a);

    a = mesh_call("tests/data/no-such-file.brep", NULL, 0);
    cr_expect(strstr(answer_reason(a), "No such file") != NULL, "%s", answer_reason(a));
    json_decref(a);

    a = mesh_call("tests/data/square.in2d", NULL, 0);
    cr_expect(strstr(answer_reason(a), "unsupported geometry format") != NULL, "%s",
              answer_reason(a));
    json_decref(a);

    json_t *req = json_pack("{s:s, s:{s:s, s:s}}", "op", "mesh", "geometry", "path",
                            "tests/data/square_quad.geo", "sha256",
                            "0000000000000000000000000000000000000000000000000000000000000000");
    a = worker_client_call(&wc, req);
    cr_expect(strstr(answer_reason(a), "sha256 is") != NULL, "%s", answer_reason(a));
    json_decref(a);
    json_decref(req);
}

Test(worker_gmsh, sha256_of_the_content_is_accepted)
{
    FILE *f = fopen("tests/data/square_quad.geo", "rb");
    cr_assert(f);
    char buf[8192];
    size_t n = fread(buf, 1, sizeof buf, f);
    fclose(f);
    char hex[65];
    sha256_hex(buf, n, hex);
    json_t *req = json_pack("{s:s, s:{s:s, s:s}}", "op", "mesh", "geometry", "path",
                            "tests/data/square_quad.geo", "sha256", hex);
    json_t *a = worker_client_call(&wc, req);
    cr_expect_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
    json_decref(a);
    json_decref(req);
}

Test(worker_gmsh, systemcall_geo_is_refused_and_runs_nothing)
{
    /* The script touches MARKER relative to the process's folder: run the worker there. */
    char dir[] = "/tmp/meshtune-test-XXXXXX";
    cr_assert(mkdtemp(dir));
    char geo[600], marker[600], cwd[4096];
    snprintf(geo, sizeof geo, "%s/evil.geo", dir);
    snprintf(marker, sizeof marker, "%s/MARKER", dir);
    cr_assert(getcwd(cwd, sizeof cwd));
    FILE *in = fopen("tests/data/systemcall.geo", "rb"), *out = fopen(geo, "wb");
    cr_assert(in && out);
    int c;
    while ((c = fgetc(in)) != EOF)
        fputc(c, out);
    fclose(in);
    fclose(out);

    char bin[4096 + 64];
    snprintf(bin, sizeof bin, "%s/%s/meshtune-worker-gmsh", cwd,
             getenv("BUILD") && *getenv("BUILD") ? getenv("BUILD") : "build");
    struct worker_client w2;
    char *argv[] = {bin, NULL};
    cr_assert_eq(chdir(dir), 0);
    cr_assert_eq(worker_client_start(&w2, argv), 0);
    cr_assert_eq(chdir(cwd), 0);
    json_t *req = json_pack("{s:s, s:{s:s}}", "op", "mesh", "geometry", "path", geo);
    json_t *a = worker_client_call(&w2, req);
    /* The worker does not run the .geo check (the daemon does, at submit): the sandbox stops
     * the script, and the failure is the geometry's. */
    cr_expect_str_eq(answer_status(a), "failed");
    cr_expect(strstr(answer_reason(a), "the sandbox stopped the geometry's process") != NULL,
              "%s", answer_reason(a));
    cr_expect_str_eq(json_string_value(json_object_get(a, "cause")), "geometry");
    worker_client_stop(&w2);
    struct stat st;
    cr_expect_neq(stat(marker, &st), 0, "the SystemCall ran: %s exists", marker);
    unlink(geo);
    unlink(marker);
    rmdir(dir);
    json_decref(a);
    json_decref(req);
}

Test(worker_gmsh, boolean_delete_and_brep_mesh)
{
    const double area = 4 - M_PI * 0.25;
    json_t *a = mesh_call("tests/data/plate_hole_occ.geo", "{\"Mesh.MeshSizeMax\": 0.1}", 0.1);
    cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
    cr_expect_float_eq(stat_num(a, "area"), area, 0.01);
    json_decref(a);
    a = mesh_call("tests/data/plate_hole.brep", "{\"Mesh.MeshSizeMax\": 0.1}", 0.1);
    cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
    cr_expect_float_eq(stat_num(a, "area"), area, 0.01);
    json_decref(a);
}

Test(worker_gmsh, relative_sizes_resolve_against_metric_size)
{
    json_t *a = mesh_call("data/fillet.geo", "{\"Mesh.MeshSizeMax\": {\"relative\": 1.5}}", 0.2);
    cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
    double v = json_number_value(json_object_get(json_object_get(a, "params"),
                                                 "Mesh.MeshSizeMax"));
    cr_expect_float_eq(v, 0.3, 1e-12);
    json_decref(a);
    a = mesh_call("data/fillet.geo", "{\"Mesh.MeshSizeMax\": {\"relative\": 1.5}}", 0);
    cr_expect(strstr(answer_reason(a), "Mesh.MeshSizeMax: a relative size needs metric.size"),
              "%s", answer_reason(a));
    json_decref(a);
}

struct bad_param {
    const char *params;
    const char *reason;
};

static const struct bad_param bad_params[] = {
    {"{\"Mesh.Nope\": 1}", "parameter Mesh.Nope: unknown to this adapter"},
    {"{\"Mesh.Algorithm\": 4}", "parameter Mesh.Algorithm: 4 is not one of its values"},
    {"{\"Mesh.Smoothing\": 2.5}", "parameter Mesh.Smoothing: expected an integer"},
    {"{\"Mesh.Smoothing\": 99}", "parameter Mesh.Smoothing: 99 is out of range"},
    {"{\"Mesh.RecombineAll\": \"yes\"}", "parameter Mesh.RecombineAll: expected true or false"},
    {"{\"Mesh.MeshSizeFactor\": \"big\"}", "parameter Mesh.MeshSizeFactor: expected a number"},
    {"{\"Mesh.Smoothing\": {\"relative\": 2}}", "parameter Mesh.Smoothing: not a length"},
};

Test(worker_gmsh, invalid_parameters_name_the_parameter)
{
    for (size_t i = 0; i < sizeof bad_params / sizeof bad_params[0]; i++) {
        json_t *a = mesh_call("data/fillet.geo", bad_params[i].params, 0.1);
        cr_expect_str_eq(answer_status(a), "failed");
        cr_expect(strstr(answer_reason(a), bad_params[i].reason) != NULL, "%s: %s",
                  bad_params[i].params, answer_reason(a));
        json_decref(a);
    }
}

Test(worker_gmsh, writes_the_mesh_when_asked)
{
    char path[] = "/tmp/meshtune-test-mesh-XXXXXX.msh";
    cr_assert_eq(worker_client_temp_file(path, 4), 0, "%s", strerror(errno));
    json_t *req = mesh_request("tests/data/square_quad.geo", NULL, 0.1);
    json_object_set_new(req, "output", json_pack("{s:s}", "path", path));
    json_t *a = worker_client_call(&wc, req);
    cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
    struct mesh m;
    char err[512];
    mesh_init(&m);
    cr_assert_eq(msh_read_file(path, &m, err, sizeof err), 0, "%s", err);
    cr_expect_eq(m.nelems, 100);
    cr_expect_eq(m.nnodes, 121);
    cr_expect_neq(mesh_find_entity(&m, 2, 1), NULL);
    cr_expect_eq(m.nphysicals >= 1, 1);
    mesh_free(&m);
    unlink(path);
    json_decref(a);
    json_decref(req);
}

Test(worker_gmsh, malformed_lines_get_an_answer_and_the_worker_goes_on)
{
    worker_client_send_raw(&wc, "{not json");
    json_t *a = worker_client_read(&wc);
    cr_expect_str_eq(answer_status(a), "failed");
    cr_expect(strstr(answer_reason(a), "bad request") != NULL, "%s", answer_reason(a));
    json_decref(a);
    worker_client_send_raw(&wc, "{\"op\": \"fly\", \"id\": 5}");
    a = worker_client_read(&wc);
    cr_expect(strstr(answer_reason(a), "unknown op") != NULL);
    cr_expect_eq(json_integer_value(json_object_get(a, "id")), 5);
    json_decref(a);

    size_t big = 2u << 20;
    char *line = malloc(big + 1);
    memset(line, ' ', big);
    line[big] = '\0';
    worker_client_send_raw(&wc, line);
    free(line);
    a = worker_client_read(&wc);
    cr_expect(strstr(answer_reason(a), "line longer than") != NULL, "%s", answer_reason(a));
    json_decref(a);

    a = mesh_call("tests/data/square_quad.geo", NULL, 0.1);
    cr_expect_str_eq(answer_status(a), "ok");
    json_decref(a);
}

/* Regional metrics end to end: Gmsh's physical curves and surface reach the metric through
 * adapters/gmsh.c (line elements with their curve entity), and the stats carry the raw counts. */
static json_t *regions_call(const char *regions_json)
{
    json_error_t je;
    json_t *req = mesh_request("tests/data/strip_regions.geo", NULL, 0);
    json_t *metric = json_loads(regions_json, 0, &je);
    cr_assert(metric, "bad test metric: %s", je.text);
    json_object_set_new(req, "metric", metric);
    json_t *a = worker_client_call(&wc, req);
    json_decref(req);
    cr_assert(a, "no answer from the worker");
    return a;
}

Test(worker_gmsh, regions_from_physical_groups)
{
    json_t *a = regions_call(
        "{\"regions\": [{\"kind\": \"thickness\", \"between\": [\"blade_left\", \"blade_right\"],"
        " \"layers\": 3, \"weight\": 2}, {\"kind\": \"thickness\", \"between\": [\"blade_left\","
        " \"blade_right\"], \"layers\": 2}, {\"kind\": \"pattern\", \"region\": \"strip\"},"
        " {\"kind\": \"fillet_pattern\", \"blade\": \"strip\", \"blade_start\": \"end_a\","
        " \"lateral\": [\"end_b\"]}]}");
    cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
    json_t *r = json_object_get(json_object_get(a, "stats"), "regions");
    cr_assert_eq(json_array_size(r), 4, "stats.regions: %zu", json_array_size(r));
    /* 20 edges on each long side, all three layers across. */
    json_t *t = json_array_get(r, 0);
    cr_expect_eq(json_integer_value(json_object_get(t, "edges")), 40);
    cr_expect_eq(json_integer_value(json_object_get(t, "mismatched")), 0);
    cr_expect_float_eq(json_number_value(json_object_get(t, "length")), 8.0, 1e-9);
    cr_expect_eq(json_integer_value(json_object_get(json_array_get(r, 1), "mismatched")), 40);
    /* eq. (5) over the strip: 84 nodes, 38 interior with four, 42 boundary with two. */
    json_t *p = json_array_get(r, 2);
    cr_expect_eq(json_integer_value(json_object_get(p, "nodes")), 84);
    cr_expect_eq(json_integer_value(json_object_get(p, "interior4")), 38);
    cr_expect_eq(json_integer_value(json_object_get(p, "boundary2")), 42);
    /* The strip as a blade whose rows start at one short end: they cross it all (E1 = 60). */
    json_t *f = json_array_get(r, 3);
    cr_expect_eq(json_integer_value(json_object_get(f, "e1")), 60);
    cr_expect_eq(json_integer_value(json_object_get(f, "e2")), 0);
    json_t *sr = json_object_get(json_object_get(a, "score"), "regions");
    cr_assert_eq(json_array_size(sr), 4);
    cr_expect_float_eq(json_number_value(json_object_get(json_array_get(sr, 0), "value")), 0,
                       1e-12);
    cr_expect_float_eq(json_number_value(json_object_get(json_array_get(sr, 1), "value")), 1,
                       1e-12);
    cr_expect_float_eq(json_number_value(json_object_get(json_array_get(sr, 2), "value")),
                       1 - 80.0 / 84, 1e-12);
    cr_expect_float_eq(json_number_value(json_object_get(json_array_get(sr, 3), "value")), 0,
                       1e-12);
    json_decref(a);

    /* A name the geometry does not have fails the evaluation, naming the field. */
    a = regions_call("{\"regions\": [{\"kind\": \"pattern\", \"region\": \"fillet_area\"}]}");
    cr_expect_str_eq(answer_status(a), "failed");
    cr_expect(strstr(answer_reason(a), "regions[0].region") &&
                  strstr(answer_reason(a), "fillet_area"),
              "%s", answer_reason(a));
    json_decref(a);
    /* A malformed region is refused before meshing. */
    a = regions_call("{\"regions\": [{\"kind\": \"thickness\", \"between\": [\"a\", \"b\"]}]}");
    cr_expect_str_eq(answer_status(a), "failed");
    cr_expect(strstr(answer_reason(a), "metric.regions[0].layers"), "%s", answer_reason(a));
    json_decref(a);
}

/* Feature resolution from the CAD curves (adapters/gmsh.c fills in each line element's span):
 * a quarter fillet forced to one edge spans 90 degrees, which the mesh alone cannot show; the
 * OpenCASCADE hole is one closed curve whose seam edge runs the short way round. */
Test(worker_gmsh, exact_curve_spans)
{
    json_t *a = mesh_call("tests/data/fillet_one_edge.geo", NULL, 0.2);
    cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
    json_t *c = json_object_get(json_object_get(a, "stats"), "curves");
    cr_expect_eq(json_integer_value(json_object_get(c, "curves")), 1);
    cr_expect_eq(json_integer_value(json_object_get(c, "edges")), 1);
    cr_expect_eq(json_integer_value(json_object_get(c, "exact")), 1);
    cr_expect_float_eq(json_number_value(json_object_get(c, "span_max")), 90.0, 1e-6);
    json_decref(a);

    a = mesh_call("tests/data/plate_hole_occ.geo", NULL, 0.2);
    cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
    c = json_object_get(json_object_get(a, "stats"), "curves");
    json_int_t n = json_integer_value(json_object_get(c, "edges"));
    cr_expect_eq(json_integer_value(json_object_get(c, "curves")), 1);
    cr_expect_eq(json_integer_value(json_object_get(c, "exact")), n);
    cr_expect(n >= 6, "%lld edges round the hole", (long long)n);
    /* equal edges round the circle: each spans 360/n, the seam edge too */
    cr_expect_float_eq(json_number_value(json_object_get(c, "span_max")), 360.0 / (double)n,
                       1e-3);
    json_decref(a);
}

/* A mesh request with a sweep (a job that scores the volume): the section is swept and
 * measured too, and the score takes the volume's terms; a sweep the section refuses fails the
 * evaluation with the sweep's reason, a malformed one the request. */
Test(worker_gmsh, sweep_measures_the_volume_too)
{
    json_t *req = mesh_request("tests/data/square_quad.geo", NULL, 0.1);
    json_object_set_new(req, "sweep", json_pack("{s:[f, f, f], s:i, s:n}", "extrude", 0.0, 0.0,
                                                0.5, "layers", 5, "layer_size"));
    json_t *a = worker_client_call(&wc, req);
    cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
    json_t *st = json_object_get(a, "stats"), *vol = json_object_get(st, "volume");
    cr_assert_not_null(vol, "stats.volume");
    cr_expect_eq(json_integer_value(json_object_get(vol, "hexahedra")),
                 json_integer_value(json_object_get(st, "quads")) * 5);
    cr_expect_eq(json_integer_value(json_object_get(vol, "inverted")), 0);
    int non_hex = 0;
    json_t *t;
    size_t i;
    json_array_foreach(json_object_get(json_object_get(a, "score"), "terms"), i, t)
        non_hex |= !strcmp(json_string_value(json_object_get(t, "name")), "non_hex");
    cr_expect(non_hex, "the score takes the volume's terms");
    json_decref(a);

    /* An axis through the square: refused by the sweep. */
    json_object_set_new(req, "sweep", json_pack("{s:{s:[i, i, i], s:[f, f, f], s:i}, s:i}",
                                                "revolve", "axis", 0, 1, 0, "point", 0.5, 0.0,
                                                0.0, "angle", 90, "layers", 4));
    a = worker_client_call(&wc, req);
    cr_expect_str_eq(answer_status(a), "failed");
    cr_expect(strstr(answer_reason(a), "sweep: ") && strstr(answer_reason(a), "revolve axis"),
              "%s", answer_reason(a));
    json_decref(a);
    json_object_set_new(req, "sweep", json_string("up"));
    a = worker_client_call(&wc, req);
    cr_expect_str_eq(answer_status(a), "failed");
    cr_expect(strstr(answer_reason(a), "sweep: expected") != NULL, "%s", answer_reason(a));
    json_decref(a);
    json_decref(req);
}
