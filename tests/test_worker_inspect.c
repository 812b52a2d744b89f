/* test_worker_inspect.c: the workers' inspect request (adapters/worker_inspect.c) — what the
 * gmsh and netgen adapters report, refusals as a mesh request's load gives them, the geometry
 * staying loaded for the evaluation that follows, shipped content, and the exec adapter's
 * "unsupported". */
#include <criterion/criterion.h>
#include <dirent.h>
#include <limits.h>
#include <stdlib.h>
#include <string.h>

#include "../util/base64.h"
#include "../util/file.h"
#include "../util/sha256.h"
#include "worker_client.h"

static struct worker_client wc;

static void start(const char *name, const char *config)
{
    cr_assert_eq(worker_client_start_binary(&wc, name, config ? "--config" : NULL, config), 0);
}

static void start_gmsh(void)
{
    start("meshtune-worker-gmsh", NULL);
}

static void start_netgen(void)
{
    start("meshtune-worker-netgen", NULL);
}

static void start_exec(void)
{
    start("meshtune-worker-exec", "adapters/examples/gmsh-exec.json");
}

static void stop(void)
{
    worker_client_stop(&wc);
}

static json_t *call(const char *fmt, const char *path)
{
    char text[8192];
    json_error_t je;
    snprintf(text, sizeof text, fmt, path);
    json_t *req = json_loads(text, 0, &je);
    cr_assert(req, "%s: %s", je.text, text);
    json_t *a = worker_client_call(&wc, req);
    json_decref(req);
    cr_assert(a, "no answer");
    return a;
}

#define INSPECT "{\"op\": \"inspect\", \"id\": 5, \"geometry\": {\"path\": \"%s\"}}"

/* The worker's children (its geometry processes), as pids into out; returns how many. */
/* The processes whose parent is `parent`; of a worker, its geometry processes, leaving out
 * the one started ahead, which has no geometry (adapters/worker_zygote.c names the others). */
static size_t children(pid_t parent, pid_t *out, size_t max)
{
    DIR *d = opendir("/proc");
    struct dirent *e;
    size_t n = 0;
    while (d && (e = readdir(d))) {
        char path[300], buf[512];
        long pid = strtol(e->d_name, NULL, 10);
        if (pid <= 0)
            continue;
        snprintf(path, sizeof path, "/proc/%ld/stat", pid);
        FILE *f = fopen(path, "r");
        size_t k = f ? fread(buf, 1, sizeof buf - 1, f) : 0;
        if (f)
            fclose(f);
        buf[k] = '\0';
        const char *p = strrchr(buf, ')');
        int ppid = 0;
        int named = strncmp(strchr(buf, '(') ? strchr(buf, '(') + 1 : "", "mt-geometry)", 12) == 0;
        if (p && sscanf(p + 2, "%*c %d", &ppid) == 1 && ppid == parent && named && n < max)
            out[n++] = (pid_t)pid;
    }
    if (d)
        closedir(d);
    return n;
}

TestSuite(inspect_gmsh, .init = start_gmsh, .fini = stop, .timeout = 120);

Test(inspect_gmsh, fillet_entities_groups_box_and_size)
{
    json_t *a = call(INSPECT, "data/fillet.geo");
    cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
    cr_expect_str_eq(json_string_value(json_object_get(a, "inspect")), "ok");
    cr_expect_eq(json_integer_value(json_object_get(a, "id")), 5);
    json_t *g = json_object_get(a, "geometry");
    cr_expect_eq(json_integer_value(json_object_get(g, "surfaces")), 1); /* one Plane Surface */
    cr_expect_eq(json_integer_value(json_object_get(g, "volumes")), 0);
    cr_expect_eq(json_integer_value(json_object_get(g, "dimension")), 2);
    cr_expect_gt(json_integer_value(json_object_get(g, "curves")), 0);
    json_t *box = json_object_get(g, "bbox");
    cr_expect_eq(json_array_size(box), 6);
    cr_expect_float_eq(json_number_value(json_array_get(box, 3)), 3.0, 1e-9);
    cr_expect_float_eq(json_number_value(json_array_get(box, 4)), 2.0, 1e-9);
    /* sqrt(3^2 + 2^2) / 20 = 0.180..., two significant digits */
    cr_expect_float_eq(json_number_value(json_object_get(g, "suggested_size")), 0.18, 1e-12);
    int section = 0;
    size_t i;
    json_t *v;
    json_array_foreach(json_object_get(g, "physical_groups"), i, v)
        section |= json_integer_value(json_object_get(v, "dim")) == 2 &&
                   !strcmp(json_string_value(json_object_get(v, "name")), "section");
    cr_expect(section, "%s", json_dumps(g, 0));
    json_decref(a);
}

Test(inspect_gmsh, the_geometry_stays_loaded_for_the_next_mesh)
{
    pid_t before[8], after[8];
    json_t *a = call(INSPECT, "data/fillet.geo");
    cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
    json_decref(a);
    size_t n = children(wc.pid, before, 8);
    cr_assert_eq(n, 1, "one geometry process after the inspect, not %zu", n);
    a = call("{\"op\": \"mesh\", \"geometry\": {\"path\": \"%s\"}, \"metric\": {\"size\": 0.2}}",
             "data/fillet.geo");
    cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
    json_decref(a);
    cr_assert_eq(children(wc.pid, after, 8), 1);
    cr_expect_eq(after[0], before[0], "the mesh loaded the geometry again");
}

Test(inspect_gmsh, unloadable_geometry_fails_with_the_mesher_reason)
{
    json_t *a = call(INSPECT, "tests/data/garbage.step");
    cr_assert_str_eq(answer_status(a), "failed");
    cr_expect_str_eq(json_string_value(json_object_get(a, "cause")), "geometry");
    const char *r = answer_reason(a);
    cr_expect(strstr(r, "tests/data/garbage.step") && strstr(r, "Gmsh cannot read it"), "%s", r);
    cr_expect(!strstr(r, "meshtune-worker") && !strstr(r, "/geometry."), "%s", r);
    json_decref(a);
    a = call("{\"op\": \"inspect\", \"geometry\": {\"path\": \"%s\", \"sha256\": \"x\"}}",
             "data/fillet.geo");
    cr_expect_str_eq(answer_status(a), "failed");
    cr_expect_str_eq(json_string_value(json_object_get(a, "cause")), "parameters");
    json_decref(a);
}

Test(inspect_gmsh, shipped_content_is_inspected)
{
    char *buf = NULL, hex[65];
    size_t n = 0;
    cr_assert_eq(file_read("data/fillet.geo", 0, &buf, &n), 0);
    sha256_hex(buf, n, hex);
    char *b64 = base64_encode(buf, n, NULL);
    json_t *req = json_pack("{s:s, s:{s:s, s:s, s:s}}", "op", "inspect", "geometry", "path",
                            "/nonexistent/fillet.geo", "sha256", hex, "content_base64", b64);
    json_t *a = worker_client_call(&wc, req);
    cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
    cr_expect_eq(json_integer_value(json_object_get(json_object_get(a, "geometry"),
                                                    "surfaces")), 1);
    json_decref(a);
    json_decref(req);
    free(b64);
    free(buf);
}

TestSuite(inspect_netgen, .init = start_netgen, .fini = stop, .timeout = 120);

Test(inspect_netgen, square_and_an_undefined_point)
{
    json_t *a = call(INSPECT, "tests/data/square.in2d");
    cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
    json_t *g = json_object_get(a, "geometry");
    cr_expect_eq(json_integer_value(json_object_get(g, "surfaces")), 1);
    cr_expect_gt(json_integer_value(json_object_get(g, "points")), 2);
    cr_expect_gt(json_number_value(json_object_get(g, "suggested_size")), 0);
    json_decref(a);
    char path[] = "/tmp/meshtune-inspect-XXXXXX.in2d";
    int fd = mkstemps(path, 5);
    cr_assert(fd >= 0);
    const char *text = "splinecurves2dv2\n5\npoints\n1 0 0\n2 1 0\n3 1 1\nsegments\n"
                       "1 0 2 1 2\n1 0 2 2 3\n1 0 2 3 7\n";
    cr_assert_eq(write(fd, text, strlen(text)), (ssize_t)strlen(text));
    close(fd);
    a = call(INSPECT, path);
    unlink(path);
    cr_assert_str_eq(answer_status(a), "failed");
    cr_expect_str_eq(json_string_value(json_object_get(a, "cause")), "geometry");
    cr_expect(strstr(answer_reason(a), path) && strstr(answer_reason(a), "point 7"), "%s",
              answer_reason(a));
    json_decref(a);
}

TestSuite(inspect_exec, .init = start_exec, .fini = stop, .timeout = 120);

Test(inspect_exec, unsupported_without_loading)
{
    json_t *a = call(INSPECT, "tests/data/square_quad.geo");
    cr_assert_str_eq(answer_status(a), "ok", "%s", answer_reason(a));
    cr_expect_str_eq(json_string_value(json_object_get(a, "inspect")), "unsupported");
    cr_expect_null(json_object_get(a, "geometry"));
    pid_t kids[4];
    cr_expect_eq(children(wc.pid, kids, 4), 0, "nothing was loaded");
    json_decref(a);
}
