/* test_worker_netgen.c: the real netgen worker ($BUILD/meshtune-worker-netgen, adapters/netgen.c
 * with the nglib shim and the .in2d checker) driven through its pipes as the pool drives it.
 * Run from the repository root (scripts/run-tests does). Every answer line must parse as JSON,
 * and nothing may follow the last one: that is how these tests see netgen's printing stay off
 * the protocol channel.
 */
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <criterion/criterion.h>
#include <jansson.h>

struct worker {
    pid_t pid;
    FILE *to, *from;
};

static void worker_start(struct worker *w)
{
    const char *build = getenv("BUILD");
    char bin[PATH_MAX];
    snprintf(bin, sizeof bin, "%s/meshtune-worker-netgen", build && *build ? build : "build");
    cr_assert_eq(access(bin, X_OK), 0, "%s is not built", bin);
    int in[2], out[2];
    cr_assert_eq(pipe(in), 0);
    cr_assert_eq(pipe(out), 0);
    w->pid = fork();
    cr_assert_geq(w->pid, 0);
    if (w->pid == 0) {
        prctl(PR_SET_PDEATHSIG, SIGKILL);
        dup2(in[0], 0);
        dup2(out[1], 1);
        /* Only the pipes: not criterion's own descriptors to its runner. */
        for (int fd = 3; fd < 1024; fd++)
            close(fd);
        execl(bin, bin, "--timeout-ms", "60000", (char *)NULL);
        _exit(127);
    }
    close(in[0]);
    close(out[1]);
    w->to = fdopen(in[1], "w");
    w->from = fdopen(out[0], "r");
    cr_assert(w->to && w->from);
}

/* Closes stdin, checks that nothing but answers was written, and reaps the worker. */
static void worker_stop(struct worker *w)
{
    fclose(w->to);
    int c = fgetc(w->from);
    cr_expect_eq(c, EOF, "stdout carries more than the answers (first extra byte %d)", c);
    fclose(w->from);
    int status;
    cr_assert_eq(waitpid(w->pid, &status, 0), w->pid);
    cr_expect(WIFEXITED(status) && WEXITSTATUS(status) == 0, "worker ended with status %#x",
              status);
}

/* Sends one request line and returns its answer (new reference). */
static json_t *ask(struct worker *w, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vfprintf(w->to, fmt, ap);
    va_end(ap);
    fputc('\n', w->to);
    fflush(w->to);
    static char line[1 << 20];
    cr_assert_not_null(fgets(line, sizeof line, w->from), "the worker closed stdout");
    json_error_t je;
    json_t *a = json_loads(line, 0, &je);
    cr_assert_not_null(a, "answer is not JSON (%s): %.200s", je.text, line);
    return a;
}

static const char *status_of(json_t *a)
{
    return json_string_value(json_object_get(a, "status"));
}

static const char *reason_of(json_t *a)
{
    const char *r = json_string_value(json_object_get(a, "reason"));
    return r ? r : "";
}

static double stat_of(json_t *a, const char *name)
{
    return json_number_value(json_object_get(json_object_get(a, "stats"), name));
}

/* A mesh request on `path` with `params` (a JSON object text). Asserts status ok. */
static json_t *mesh_ok(struct worker *w, const char *path, const char *params)
{
    json_t *a = ask(w, "{\"op\":\"mesh\",\"geometry\":{\"path\":\"%s\"},\"params\":%s}", path,
                    params);
    cr_assert_str_eq(status_of(a), "ok", "%s %s: %s", path, params, reason_of(a));
    cr_assert_eq(stat_of(a, "inverted"), 0, "%s %s: inverted elements", path, params);
    return a;
}

/* ---- describe ---- */

struct expected_param {
    const char *name, *type;
    double def; /* netgen 6.2.1905's Ng_Meshing_Parameters() (nglib.h documents the same) */
    int relative;
};

static const struct expected_param expected_space[] = {
    {"maxh", "real", 1000, 1},
    {"minh", "real", 0, 1},
    {"grading", "real", 0.3, 0},
    {"elementsperedge", "real", 2, 0},
    {"elementspercurve", "real", 2, 0},
    {"quad_dominated", "bool", 0, 0},
    {"optsteps_2d", "int", 3, 0},
};

Test(worker_netgen, describe_lists_space_with_nglib_defaults, .timeout = 60)
{
    struct worker w;
    worker_start(&w);
    json_t *a = ask(&w, "{\"op\":\"describe\",\"id\":7}");
    cr_assert_str_eq(status_of(a), "ok");
    cr_expect_eq(json_integer_value(json_object_get(a, "id")), 7);
    cr_expect_str_eq(json_string_value(json_object_get(a, "adapter")), "netgen");
    const char *version = json_string_value(json_object_get(a, "version"));
    cr_assert_not_null(version);
    unsigned major, minor, release;
    cr_expect_eq(sscanf(version, "%u.%u.%u", &major, &minor, &release), 3,
                 "version '%s' is not the loaded nglib's", version);

    /* .in2d only, and no script check: in2d_check.h reads the file strictly at load. */
    json_t *formats = json_object_get(a, "formats");
    cr_expect_eq(json_array_size(formats), 1);
    cr_expect_str_eq(json_string_value(json_array_get(formats, 0)), "in2d");
    cr_expect(json_is_null(json_object_get(a, "script_check")));

    json_t *params = json_object_get(a, "parameters");
    size_t n = sizeof expected_space / sizeof expected_space[0];
    cr_assert_eq(json_array_size(params), n);
    for (size_t i = 0; i < n; i++) {
        const struct expected_param *e = &expected_space[i];
        json_t *p = json_array_get(params, i);
        cr_expect_str_eq(json_string_value(json_object_get(p, "name")), e->name);
        cr_expect_str_eq(json_string_value(json_object_get(p, "type")), e->type, "%s", e->name);
        json_t *def = json_object_get(p, "default");
        double d = json_is_boolean(def) ? json_is_true(def) : json_number_value(def);
        cr_expect(fabs(d - e->def) < 1e-12, "%s: default %g, nglib's is %g", e->name, d,
                  e->def);
        cr_expect_eq(json_is_true(json_object_get(p, "relative")), e->relative, "%s", e->name);
        const char *meaning = json_string_value(json_object_get(p, "meaning"));
        cr_expect(meaning && *meaning, "%s has no meaning", e->name);
        if (strcmp(e->type, "bool") != 0) {
            double lo = json_number_value(json_object_get(p, "min"));
            double hi = json_number_value(json_object_get(p, "max"));
            cr_expect(lo <= e->def && e->def <= hi, "%s: default outside [%g, %g]", e->name, lo,
                      hi);
        }
    }
    json_decref(a);
    worker_stop(&w);
}

/* ---- meshing known geometries ---- */

Test(worker_netgen, square_defaults_and_quads, .timeout = 120)
{
    struct worker w;
    worker_start(&w);

    /* nglib's defaults on the unit square: 2 segments per side, 6 triangles. */
    json_t *a = mesh_ok(&w, "tests/data/square.in2d", "{}");
    cr_expect(stat_of(a, "elements") >= 4 && stat_of(a, "elements") <= 12, "%g elements",
              stat_of(a, "elements"));
    cr_expect_eq(stat_of(a, "quads"), 0);
    cr_expect(fabs(stat_of(a, "area") - 1) < 1e-9, "area %g", stat_of(a, "area"));
    json_decref(a);

    a = mesh_ok(&w, "tests/data/square.in2d", "{\"maxh\":0.1}");
    cr_expect(stat_of(a, "elements") >= 150 && stat_of(a, "elements") <= 350, "%g elements",
              stat_of(a, "elements"));
    cr_expect_eq(stat_of(a, "quads"), 0, "triangles only without quad_dominated");
    json_decref(a);

    /* quad_dominated on a square with 10 segments a side: netgen makes the 10 x 10 grid. */
    a = mesh_ok(&w, "tests/data/square.in2d", "{\"maxh\":0.1,\"quad_dominated\":true}");
    cr_expect_eq(stat_of(a, "elements"), 100);
    cr_expect_eq(stat_of(a, "quads"), 100, "%g of %g are quads", stat_of(a, "quads"),
                 stat_of(a, "elements"));
    cr_expect_eq(stat_of(a, "triangles"), 0);
    cr_expect(fabs(stat_of(a, "area") - 1) < 1e-9);
    json_decref(a);
    worker_stop(&w);
}

Test(worker_netgen, curved_geometries, .timeout = 120)
{
    struct worker w;
    worker_start(&w);
    /* 2 x 1 plate less a hole of radius 0.25: 2 - pi/16 = 1.8037, a little more for the
     * polygonal hole. */
    json_t *a = mesh_ok(&w, "tests/data/plate_hole.in2d", "{\"maxh\":0.1}");
    double area = stat_of(a, "area");
    cr_expect(area > 1.8037 && area < 1.815, "plate area %g", area);
    cr_expect(stat_of(a, "elements") > 200, "%g elements", stat_of(a, "elements"));
    json_decref(a);

    /* Quad-dominated on a curved domain: mostly quads, with a few triangles where the rules
     * cannot close the front with quads. */
    a = mesh_ok(&w, "tests/data/plate_hole.in2d", "{\"maxh\":0.1,\"quad_dominated\":true}");
    double quads = stat_of(a, "quads"), elements = stat_of(a, "elements");
    cr_expect(quads >= 0.8 * elements, "%g of %g are quads", quads, elements);
    json_decref(a);

    /* L-bracket with a fillet: legs 2 x 0.5, area 1.75 + (0.09 - pi 0.09 / 4) = 1.7693. */
    a = mesh_ok(&w, "tests/data/bracket_fillet.in2d", "{\"maxh\":0.05}");
    area = stat_of(a, "area");
    cr_expect(area > 1.7693 && area < 1.775, "bracket area %g", area);
    json_decref(a);
    worker_stop(&w);
}

Test(worker_netgen, same_request_same_mesh, .timeout = 120)
{
    struct worker w;
    worker_start(&w);
    const char *params = "{\"maxh\":0.08,\"grading\":0.5,\"optsteps_2d\":5}";
    json_t *first = mesh_ok(&w, "tests/data/plate_hole.in2d", params);
    /* Something different in between must not change the next answer. */
    json_decref(mesh_ok(&w, "tests/data/plate_hole.in2d",
                        "{\"maxh\":0.3,\"quad_dominated\":true,\"elementspercurve\":5}"));
    json_t *second = mesh_ok(&w, "tests/data/plate_hole.in2d", params);
    cr_expect(json_equal(json_object_get(first, "stats"), json_object_get(second, "stats")),
              "stats differ between two identical requests");
    cr_expect(json_equal(json_object_get(json_object_get(first, "score"), "total"),
                         json_object_get(json_object_get(second, "score"), "total")));
    json_decref(first);
    json_decref(second);
    worker_stop(&w);
}

Test(worker_netgen, smaller_maxh_more_elements, .timeout = 120)
{
    struct worker w;
    worker_start(&w);
    const double maxh[] = {0.4, 0.2, 0.1, 0.05};
    double previous = 0;
    for (size_t i = 0; i < sizeof maxh / sizeof maxh[0]; i++) {
        char params[64];
        snprintf(params, sizeof params, "{\"maxh\":%g}", maxh[i]);
        json_t *a = mesh_ok(&w, "tests/data/bracket_fillet.in2d", params);
        double n = stat_of(a, "elements");
        cr_expect_gt(n, previous, "maxh %g: %g elements, not more than %g", maxh[i], n,
                     previous);
        previous = n;
        json_decref(a);
    }
    worker_stop(&w);
}

Test(worker_netgen, relative_maxh_is_a_fraction_of_the_target_size, .timeout = 120)
{
    struct worker w;
    worker_start(&w);
    json_t *absolute = mesh_ok(&w, "tests/data/square.in2d", "{\"maxh\":0.1}");
    json_t *relative = ask(&w, "{\"op\":\"mesh\",\"geometry\":{\"path\":\"tests/data/"
                               "square.in2d\"},\"params\":{\"maxh\":{\"relative\":0.5}},"
                               "\"metric\":{\"size\":0.2}}");
    cr_assert_str_eq(status_of(relative), "ok", "%s", reason_of(relative));
    cr_expect_eq(stat_of(relative, "elements"), stat_of(absolute, "elements"));
    json_decref(absolute);
    json_decref(relative);
    worker_stop(&w);
}

/* ---- refusals: clear messages, and the worker keeps serving ---- */

struct bad_geometry {
    const char *name; /* file name written in a temporary folder */
    const char *text; /* NULL: the file does not exist */
    const char *reason; /* substring of the failure reason */
};

static const struct bad_geometry bad_geometries[] = {
    {"missing.in2d", NULL, "missing.in2d"},
    {"garbage.in2d", "hello world\n1 2 3\n", "not a netgen 2D geometry"},
    {"empty.in2d", "", "empty file"},
    {"v1.in2d", "splinecurves2d\n5\n4\n0 0 1\n", "expected 'splinecurves2dv2'"},
    {"open.in2d",
     "splinecurves2dv2\n5\npoints\n1 0 0\n2 1 0\n3 1 1\nsegments\n1 0 2 1 2\n1 0 2 2 3\n",
     "boundary of domain 1 is not closed"},
    {"clockwise.in2d",
     "splinecurves2dv2\n5\npoints\n1 0 0\n2 1 0\n3 1 1\n4 0 1\nsegments\n0 1 2 1 2\n"
     "0 1 2 2 3\n0 1 2 3 4\n0 1 2 4 1\n",
     "runs clockwise"},
    {"badref.in2d",
     "splinecurves2dv2\n5\npoints\n1 0 0\n2 1 0\nsegments\n1 0 2 1 7\n",
     "line 7: segment 1 references point 7, which is not defined"},
    {"gap.in2d",
     "splinecurves2dv2\n5\npoints\n1 0 0\n2 1 0\n4 0 1\nsegments\n1 0 2 1 2\n1 0 2 2 4\n"
     "1 0 2 4 1\n",
     "point 3 is missing"},
    {"copy.in2d",
     "splinecurves2dv2\n5\npoints\n1 0 0\n2 1 0\n3 1 1\nsegments\n1 0 2 1 2 -copy=2\n",
     "-copy="},
    {"longname.in2d",
     "splinecurves2dv2\n5\npoints\n1 0 0\n2 1 0\n3 0 1\nsegments\n1 0 2 1 2\n1 0 2 2 3\n"
     "1 0 2 3 1\nmaterials\n1 aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa\n",
     "material name"},
    {"square.geo", "Point(1) = {0, 0, 0};\n", "reads only .in2d"},
};

Test(worker_netgen, bad_geometry_is_refused_clearly_and_worker_serves_on, .timeout = 120)
{
    char dir[] = "/tmp/meshtune-test-netgen-XXXXXX";
    cr_assert_not_null(mkdtemp(dir));
    struct worker w;
    worker_start(&w);
    for (size_t i = 0; i < sizeof bad_geometries / sizeof bad_geometries[0]; i++) {
        const struct bad_geometry *b = &bad_geometries[i];
        char path[PATH_MAX];
        snprintf(path, sizeof path, "%s/%s", dir, b->name);
        if (b->text) {
            FILE *f = fopen(path, "w");
            cr_assert_not_null(f);
            fputs(b->text, f);
            fclose(f);
        }
        json_t *a = ask(&w, "{\"op\":\"mesh\",\"geometry\":{\"path\":\"%s\"}}", path);
        cr_expect_str_eq(status_of(a), "failed", "%s was accepted", b->name);
        cr_expect(strstr(reason_of(a), b->reason) != NULL, "%s: reason '%s' lacks '%s'",
                  b->name, reason_of(a), b->reason);
        cr_expect(strstr(reason_of(a), path) != NULL, "%s: reason '%s' does not name the file",
                  b->name, reason_of(a));
        json_decref(a);
        /* ... and the same worker still meshes. */
        json_decref(mesh_ok(&w, "tests/data/square.in2d", "{}"));
        if (b->text)
            unlink(path);
    }
    worker_stop(&w);
    rmdir(dir);
}

struct bad_param {
    const char *params;
    const char *name; /* must appear in the reason */
};

static const struct bad_param bad_params[] = {
    {"{\"maxh\":-1}", "maxh"},
    {"{\"maxh\":0}", "maxh"},
    {"{\"minh\":-0.5}", "minh"},
    {"{\"grading\":2}", "grading"},
    {"{\"elementsperedge\":0}", "elementsperedge"},
    {"{\"elementspercurve\":1000}", "elementspercurve"},
    {"{\"optsteps_2d\":99}", "optsteps_2d"},
    {"{\"optsteps_2d\":1.5}", "optsteps_2d"},
    {"{\"quad_dominated\":\"yes\"}", "quad_dominated"},
    {"{\"fineness\":0.5}", "fineness"}, /* not passed to the 2D mesher, so not in the space */
    {"{\"maxh\":0.1,\"minh\":0.2}", "minh"},
};

Test(worker_netgen, out_of_range_parameter_is_named, .timeout = 120)
{
    struct worker w;
    worker_start(&w);
    for (size_t i = 0; i < sizeof bad_params / sizeof bad_params[0]; i++) {
        const struct bad_param *b = &bad_params[i];
        json_t *a = ask(&w, "{\"op\":\"mesh\",\"geometry\":{\"path\":\"tests/data/square.in2d\"},"
                            "\"params\":%s}", b->params);
        cr_expect_str_eq(status_of(a), "failed", "%s was accepted", b->params);
        cr_expect(strstr(reason_of(a), b->name) != NULL, "%s: reason '%s' does not name %s",
                  b->params, reason_of(a), b->name);
        json_decref(a);
    }
    json_decref(mesh_ok(&w, "tests/data/square.in2d", "{\"maxh\":0.5}"));
    worker_stop(&w);
}

Test(worker_netgen, writes_the_mesh_with_domains_and_boundary_lines, .timeout = 120)
{
    char path[] = "/tmp/meshtune-test-netgen-XXXXXX.msh";
    int fd = mkstemps(path, 4);
    cr_assert_geq(fd, 0);
    close(fd);
    struct worker w;
    worker_start(&w);
    json_t *a = ask(&w, "{\"op\":\"mesh\",\"geometry\":{\"path\":\"tests/data/plate_hole.in2d\"},"
                        "\"params\":{\"maxh\":0.2},\"output\":{\"path\":\"%s\"}}", path);
    cr_assert_str_eq(status_of(a), "ok", "%s", reason_of(a));
    json_decref(a);
    worker_stop(&w);

    /* MSH 4.1 $Entities: "numPoints numCurves numSurfaces numVolumes" — the plate's 8 geometry
     * segments and its one domain. */
    FILE *f = fopen(path, "r");
    cr_assert_not_null(f);
    char line[256];
    int found = 0;
    unsigned np, nc, ns, nv;
    while (fgets(line, sizeof line, f))
        if (!strncmp(line, "$Entities", 9)) {
            found = fgets(line, sizeof line, f) != NULL &&
                    sscanf(line, "%u %u %u %u", &np, &nc, &ns, &nv) == 4;
            break;
        }
    fclose(f);
    unlink(path);
    cr_assert(found, "no $Entities section");
    cr_expect_eq(nc, 8, "%u curves", nc);
    cr_expect_eq(ns, 1, "%u surfaces", ns);
}
