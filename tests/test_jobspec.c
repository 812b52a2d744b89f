/* test_jobspec.c: proto/jobspec.c — job.submit params into the normalized spec: defaults,
 * preset expansion and overrides, variables and fixed values against an adapter space, and
 * every refusal with its code and the field it names, including geometry paths that try to
 * leave the allowed directories through ".." or a symlink. */
#include <criterion/criterion.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "../proto/jobspec.h"
#include "support/adapters_fixture.h"
#include "../mesh/metric_json.h"


#define GEO "\"geometry\":{\"format\":\"geo\",\"content\":\"Point(1)={0,0,0};\"}"

static json_t *adapters;
static char tmpdir[256], allowed[512], outside[512];

static void setup(void)
{
    char path[PATH_MAX + 32];
    FILE *f;
    adapters = json_loads(test_adapters_json, 0, NULL);
    cr_assert_not_null(adapters);
    snprintf(tmpdir, sizeof tmpdir, "/tmp/test_jobspec.XXXXXX");
    cr_assert_not_null(mkdtemp(tmpdir));
    snprintf(allowed, sizeof allowed, "%s/allowed", tmpdir);
    snprintf(outside, sizeof outside, "%s/outside", tmpdir);
    cr_assert_eq(mkdir(allowed, 0700), 0);
    cr_assert_eq(mkdir(outside, 0700), 0);
    snprintf(path, sizeof path, "%s/part.geo", allowed);
    cr_assert_not_null(f = fopen(path, "w"));
    fputs("Point(1) = {0, 0, 0};\n", f);
    fclose(f);
    snprintf(path, sizeof path, "%s/secret.geo", outside);
    cr_assert_not_null(f = fopen(path, "w"));
    fputs("Point(2) = {1, 0, 0};\n", f);
    fclose(f);
    snprintf(path, sizeof path, "%s/link.geo", allowed);
    char target[PATH_MAX + 32];
    snprintf(target, sizeof target, "%s/secret.geo", outside);
    cr_assert_eq(symlink(target, path), 0);
    snprintf(path, sizeof path, "%s/linkdir", allowed);
    cr_assert_eq(symlink(outside, path), 0);
    snprintf(path, sizeof path, "%s/part.msh", allowed);
    cr_assert_not_null(f = fopen(path, "w"));
    fputs("$MeshFormat\n", f);
    fclose(f);
    snprintf(path, sizeof path, "%s/empty.geo", allowed);
    cr_assert_not_null(f = fopen(path, "w"));
    fclose(f);
    snprintf(path, sizeof path, "%s/sub", allowed);
    cr_assert_eq(mkdir(path, 0700), 0);
}

static void teardown(void)
{
    char cmd[PATH_MAX + 16];
    json_decref(adapters);
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", tmpdir);
    if (system(cmd) != 0)
        cr_log_warn("could not remove %s", tmpdir);
}

TestSuite(jobspec, .init = setup, .fini = teardown);

/* Validates params given as JSON text with "@" replaced by the allowed dir and "%" by the
 * outside dir. */
static int validate(const char *text, struct jobspec *js, struct rpc_error *e, size_t max_geo)
{
    char buf[8192];
    size_t o = 0;
    const char *dirs[] = {allowed};
    struct jobspec_limits lim = {max_geo, dirs, 1};
    for (const char *p = text; *p && o < sizeof buf - PATH_MAX; p++) {
        if (*p == '@' || *p == '%')
            o += (size_t)snprintf(buf + o, sizeof buf - o, "%s", *p == '@' ? allowed : outside);
        else
            buf[o++] = *p;
    }
    buf[o] = '\0';
    json_error_t jerr;
    json_t *params = json_loads(buf, 0, &jerr);
    cr_assert_not_null(params, "bad test JSON: %s: %s", buf, jerr.text);
    memset(e, 0, sizeof *e);
    int rc = jobspec_validate(params, adapters, &lim, js, e);
    json_decref(params);
    return rc;
}

static const struct {
    const char *params;
    int code;
    const char *frag;
} refusals[] = {
    /* shape */
    {"{}", RPC_INVALID_PARAMS, "params.geometry: missing"},
    {"{" GEO ",\"colour\":1}", RPC_INVALID_PARAMS, "params.colour: unknown field"},
    {"{" GEO ",\"seed\":\"7\"}", RPC_INVALID_PARAMS, "params.seed: expected an integer"},
    {"{" GEO ",\"seed\":-1}", RPC_INVALID_PARAMS, "params.seed: expected an integer 0.."},
    {"{" GEO ",\"priority\":101}", RPC_INVALID_PARAMS, "params.priority: expected an integer"},
    {"{" GEO ",\"project\":\"a b\"}", RPC_INVALID_PARAMS, "params.project: expected 1..64"},
    {"{" GEO ",\"adapter\":\"ansys\"}", RPC_UNKNOWN_ADAPTER,
     "params.adapter: unknown adapter 'ansys' (gmsh, netgen)"},
    /* ga */
    {"{" GEO ",\"ga\":{\"preset\":\"quick\"}}", RPC_INVALID_PARAMS,
     "params.ga.preset: unknown preset 'quick' (fast, medium, slow, guided, paper-fast, paper-medium, paper-slow)"},
    {"{" GEO ",\"ga\":{\"overrides\":{\"guided\":-1}}}", RPC_INVALID_PARAMS,
     "params.ga.overrides.guided: expected an integer 0..10000"},
    /* warm_start */
    {"{" GEO ",\"warm_start\":3}", RPC_INVALID_PARAMS,
     "params.warm_start: expected an array of at most 16 job ids"},
    {"{" GEO ",\"warm_start\":[1,0]}", RPC_INVALID_PARAMS,
     "params.warm_start[1]: expected a job id (a positive integer)"},
    {"{" GEO ",\"warm_start\":[\"4\"]}", RPC_INVALID_PARAMS,
     "params.warm_start[0]: expected a job id"},
    {"{" GEO ",\"warm_start\":[4,5,4]}", RPC_INVALID_PARAMS,
     "params.warm_start[2]: job 4 is already listed at [0]"},
    {"{" GEO ",\"ga\":{\"overrides\":{\"popsize\":3}}}", RPC_INVALID_PARAMS,
     "params.ga.overrides.popsize: unknown field"},
    {"{" GEO ",\"ga\":{\"overrides\":{\"population\":0}}}", RPC_INVALID_PARAMS,
     "params.ga.overrides.population: expected an integer 1..10000, got 0"},
    {"{" GEO ",\"ga\":{\"overrides\":{\"mutation\":1.5}}}", RPC_INVALID_PARAMS,
     "params.ga.overrides.mutation: expected a number in [0, 1]"},
    {"{" GEO ",\"ga\":{\"overrides\":{\"selection\":\"rank\"}}}", RPC_INVALID_PARAMS,
     "params.ga.overrides.selection: unknown selection 'rank' (roulette, tournament)"},
    {"{" GEO ",\"ga\":{\"overrides\":{\"stratified\":1}}}", RPC_INVALID_PARAMS,
     "params.ga.overrides.stratified: expected true or false"},
    {"{" GEO ",\"ga\":[]}", RPC_INVALID_PARAMS, "params.ga: expected an object"},
    /* metric */
    {"{" GEO ",\"metric\":{\"size\":-1}}", RPC_INVALID_PARAMS, "params.metric.size"},
    {"{" GEO ",\"metric\":{\"weights\":{\"beauty\":1}}}", RPC_INVALID_PARAMS,
     "params.metric.weights.beauty: unknown field"},
    {"{" GEO ",\"metric\":{\"max_edge\":{\"relative\":1.5}}}", RPC_INVALID_PARAMS,
     "params.metric.max_edge: {\"relative\": r} needs metric.size"},
    {"{" GEO ",\"metric\":{\"size\":0.2,\"max_edge\":{\"relative\":-1}}}",
     RPC_INVALID_PARAMS, "params.metric.max_edge: expected a positive number, null or"},
    {"{" GEO ",\"metric\":{\"size\":0.2,\"max_edge\":{\"factor\":2}}}", RPC_INVALID_PARAMS,
     "params.metric.max_edge"},
    {"{" GEO ",\"metric\":{\"max_span_deg\":22.4}}", RPC_INVALID_PARAMS,
     "params.metric.max_span_deg: expected a multiple of 0.5"},
    {"{" GEO ",\"metric\":{\"weights\":\"fancy\"}}", RPC_INVALID_PARAMS,
     "params.metric.weights: unknown weight set 'fancy'"},
    /* variables */
    {"{" GEO ",\"variables\":[]}", RPC_INVALID_PARAMS, "params.variables: expected an array of 1..32"},
    {"{" GEO ",\"variables\":[{\"name\":\"Mesh.Foo\"}]}", RPC_INVALID_PARAMS,
     "params.variables[0].name: unknown parameter 'Mesh.Foo' for adapter gmsh"},
    {"{" GEO ",\"variables\":[{\"name\":\"Mesh.Smoothing\"},{\"name\":\"Mesh.Smoothing\"}]}",
     RPC_INVALID_PARAMS, "params.variables[1].name: 'Mesh.Smoothing' listed twice (also "
     "params.variables[0])"},
    {"{" GEO ",\"variables\":[{\"name\":\"Mesh.MeshSizeFactor\",\"min\":0.01}]}",
     RPC_INVALID_PARAMS, "params.variables[0].min: expected a number in [0.05, 20], got 0.01"},
    {"{" GEO ",\"variables\":[{\"name\":\"Mesh.MeshSizeFactor\",\"max\":30}]}",
     RPC_INVALID_PARAMS, "params.variables[0].max: expected a number in [0.05, 20], got 30"},
    {"{" GEO ",\"variables\":[{\"name\":\"Mesh.MeshSizeFactor\",\"min\":2,\"max\":2}]}",
     RPC_INVALID_PARAMS, "params.variables[0]: min 2 must be below max 2"},
    {"{" GEO ",\"variables\":[{\"name\":\"Mesh.MeshSizeFactor\",\"bits\":0}]}",
     RPC_INVALID_PARAMS, "params.variables[0].bits: expected an integer 1..30, got 0"},
    {"{" GEO ",\"variables\":[{\"name\":\"Mesh.MeshSizeFactor\",\"bits\":31}]}",
     RPC_INVALID_PARAMS, "params.variables[0].bits: expected an integer 1..30, got 31"},
    {"{" GEO ",\"variables\":[{\"name\":\"Mesh.Smoothing\",\"min\":1.5}]}", RPC_INVALID_PARAMS,
     "params.variables[0].min: expected an integer"},
    {"{" GEO ",\"variables\":[{\"name\":\"Mesh.Algorithm\",\"min\":1}]}", RPC_INVALID_PARAMS,
     "params.variables[0].min: Mesh.Algorithm is categorical"},
    {"{" GEO ",\"variables\":[{\"name\":\"Mesh.Algorithm\",\"values\":[1,3]}]}",
     RPC_INVALID_PARAMS, "params.variables[0].values[1]: 3 is not a value of Mesh.Algorithm"},
    {"{" GEO ",\"variables\":[{\"name\":\"Mesh.Algorithm\",\"values\":[1,1]}]}",
     RPC_INVALID_PARAMS, "params.variables[0].values[1]: 1 listed twice"},
    {"{" GEO ",\"variables\":[{\"name\":\"Mesh.Algorithm\",\"values\":[1,2,5],\"bits\":1}]}",
     RPC_INVALID_PARAMS, "params.variables[0].bits: 1 bits cannot hold 3 values"},
    {"{" GEO ",\"variables\":[{\"name\":\"Mesh.MeshSizeFactor\",\"values\":[1,2]}]}",
     RPC_INVALID_PARAMS, "params.variables[0].values: only for categorical parameters"},
    {"{" GEO ",\"variables\":[{\"name\":\"Mesh.RecombineAll\",\"bits\":2}]}",
     RPC_INVALID_PARAMS, "params.variables[0].bits: Mesh.RecombineAll is a bool: 1 bit"},
    {"{" GEO ",\"variables\":[{\"name\":\"Mesh.Smoothing\",\"step\":1}]}", RPC_INVALID_PARAMS,
     "params.variables[0].step: unknown field"},
    /* a relative variable resolves inside its parameter's range, or is refused at once */
    {"{" GEO ",\"metric\":{\"size\":1e308},\"variables\":[{\"name\":\"Mesh.MeshSizeMax\","
     "\"relative\":true,\"min\":0.67,\"max\":1.5}]}", RPC_INVALID_PARAMS,
     "params.variables[0].min: 0.67 x params.metric.size = 6.7e+307, outside Mesh.MeshSizeMax's "
     "range [0, 1e+22]"},
    {"{" GEO ",\"metric\":{\"size\":0.1},\"variables\":[{\"name\":\"Mesh.MeshSizeFactor\","
     "\"relative\":true,\"min\":1,\"max\":300}]}", RPC_INVALID_PARAMS,
     "params.variables[0].max: 300 x params.metric.size = 30, outside Mesh.MeshSizeFactor's "
     "range [0.05, 20]"},
    /* the script check the description names applies to that format */
    {"{\"geometry\":{\"format\":\"geo\",\"content\":\"SystemCall \\\"touch /tmp/x\\\";\"}}",
     RPC_INVALID_GEOMETRY, "params.geometry: line 1: SystemCall"},
    /* fixed */
    {"{" GEO ",\"fixed\":{\"Mesh.Foo\":1}}", RPC_INVALID_PARAMS,
     "params.fixed.Mesh.Foo: unknown parameter for adapter gmsh"},
    {"{" GEO ",\"fixed\":{\"Mesh.MeshSizeFactor\":0.5}}", RPC_INVALID_PARAMS,
     "params.fixed.Mesh.MeshSizeFactor: also listed in params.variables[0]"},
    {"{" GEO ",\"variables\":[{\"name\":\"Mesh.Algorithm\"}],\"fixed\":{\"Mesh.Smoothing\":21}}",
     RPC_INVALID_PARAMS, "params.fixed.Mesh.Smoothing: 21 is out of range [0, 20]"},
    {"{" GEO ",\"variables\":[{\"name\":\"Mesh.Algorithm\"}],\"fixed\":{\"Mesh.Smoothing\":2.5}}",
     RPC_INVALID_PARAMS, "params.fixed.Mesh.Smoothing: expected an integer"},
    {"{" GEO ",\"variables\":[{\"name\":\"Mesh.Smoothing\"}],\"fixed\":{\"Mesh.Algorithm\":3}}",
     RPC_INVALID_PARAMS, "params.fixed.Mesh.Algorithm: 3 is not one of its values"},
    {"{" GEO ",\"variables\":[{\"name\":\"Mesh.Smoothing\"}],\"fixed\":{\"Mesh.RecombineAll\":2}}",
     RPC_INVALID_PARAMS, "params.fixed.Mesh.RecombineAll: expected true or false (or 0/1)"},
    {"{" GEO ",\"variables\":[{\"name\":\"Mesh.Smoothing\"}],"
     "\"fixed\":{\"Mesh.MeshSizeMax\":{\"relative\":2}}}",
     RPC_INVALID_PARAMS, "params.fixed.Mesh.MeshSizeMax: a relative size needs metric.size"},
    {"{" GEO ",\"variables\":[{\"name\":\"Mesh.Algorithm\"}],"
     "\"fixed\":{\"Mesh.Smoothing\":{\"relative\":2}}}",
     RPC_INVALID_PARAMS, "params.fixed.Mesh.Smoothing: not a length, cannot be relative"},
    {"{" GEO ",\"variables\":[{\"name\":\"Mesh.Algorithm\"}],\"fixed\":{\"Mesh.Smoothing\":\"1\"}}",
     RPC_INVALID_PARAMS, "params.fixed.Mesh.Smoothing: expected a number"},
    /* geometry */
    {"{\"geometry\":{\"format\":\"geo\"}}", RPC_INVALID_PARAMS,
     "params.geometry: expected one of content, content_base64, path"},
    {"{\"geometry\":{\"format\":\"geo\",\"content\":\"x\",\"path\":\"/a.geo\"}}",
     RPC_INVALID_PARAMS, "params.geometry: content and path both given"},
    {"{\"geometry\":{\"format\":\"dxf\",\"content\":\"x\"}}", RPC_INVALID_PARAMS,
     "params.geometry.format: the adapter does not read dxf files (it reads geo, step, stp, brep, "
     "iges, igs)"},
    {"{\"geometry\":{\"content\":\"x\"}}", RPC_INVALID_PARAMS,
     "params.geometry.format: missing (needed with inline content)"},
    /* a mesh is not a geometry gmsh meshes: its describe does not list msh */
    {"{\"geometry\":{\"format\":\"msh\",\"content\":\"x\"}}", RPC_INVALID_PARAMS,
     "params.geometry.format: the adapter does not read msh files"},
    {"{\"geometry\":{\"path\":\"@/part.msh\"}}", RPC_INVALID_PARAMS,
     "params.geometry.format: the adapter does not read msh files"},
    {"{\"geometry\":{\"format\":\"in2d\",\"content\":\"x\"}}", RPC_INVALID_PARAMS,
     "params.geometry.format: the adapter does not read in2d files"},
    {"{\"geometry\":{\"format\":\"geo\",\"content\":\"\"}}", RPC_INVALID_PARAMS,
     "params.geometry.content: must not be empty"},
    {"{\"geometry\":{\"format\":\"geo\",\"content\":\"0123456789012345678901234567890123\"}}",
     RPC_LIMIT_EXCEEDED, "params.geometry.content: 34 bytes exceeds the 32-byte geometry limit"},
    {"{\"geometry\":{\"format\":\"step\",\"content_base64\":\"abc\"}}", RPC_INVALID_PARAMS,
     "params.geometry.content_base64: invalid base64 (length 3"},
    {"{\"geometry\":{\"format\":\"step\",\"content_base64\":\"ab!d\"}}", RPC_INVALID_PARAMS,
     "params.geometry.content_base64: invalid base64 at offset 2"},
    {"{\"geometry\":{\"format\":\"step\",\"content_base64\":\"a=bc\"}}", RPC_INVALID_PARAMS,
     "params.geometry.content_base64: invalid base64 at offset 1"},
    {"{\"geometry\":{\"format\":\"step\",\"content_base64\":"
     "\"MDEyMzQ1Njc4OTAxMjM0NTY3ODkwMTIzNDU2Nzg5MDEy\"}}",
     RPC_LIMIT_EXCEEDED, "geometry limit"},
    {"{\"geometry\":{\"path\":\"relative/part.geo\"}}", RPC_INVALID_PARAMS,
     "params.geometry.path: expected an absolute path"},
    {"{\"geometry\":{\"path\":\"%/secret.geo\"}}", RPC_INVALID_PARAMS,
     "is outside the allowed geometry directories"},
    {"{\"geometry\":{\"path\":\"@/../outside/secret.geo\"}}", RPC_INVALID_PARAMS,
     "is outside the allowed geometry directories"},
    {"{\"geometry\":{\"path\":\"@/sub/../../outside/secret.geo\"}}", RPC_INVALID_PARAMS,
     "is outside the allowed geometry directories"},
    {"{\"geometry\":{\"path\":\"@/link.geo\"}}", RPC_INVALID_PARAMS,
     "is outside the allowed geometry directories"},
    {"{\"geometry\":{\"path\":\"@/linkdir/secret.geo\"}}", RPC_INVALID_PARAMS,
     "is outside the allowed geometry directories"},
    {"{\"geometry\":{\"path\":\"@/../outside/nothing.geo\"}}", RPC_INVALID_PARAMS,
     "is outside the allowed geometry directories"}, /* no existence oracle outside */
    {"{\"geometry\":{\"path\":\"@/missing.geo\"}}", RPC_INVALID_PARAMS,
     "params.geometry.path: cannot open"},
    {"{\"geometry\":{\"path\":\"@/sub\"}}", RPC_INVALID_PARAMS, "is not a regular file"},
    {"{\"geometry\":{\"path\":\"@/empty.geo\"}}", RPC_INVALID_PARAMS, "the geometry is empty"},
    {"{\"geometry\":{\"path\":\"@x/part.geo\"}}", RPC_INVALID_PARAMS,
     "is outside the allowed geometry directories"}, /* a sibling with the dir as prefix */
    /* bundles (the limit here is 32 bytes for all of a bundle's files) */
    {"{\"geometry\":{\"format\":\"geo\",\"content\":\"x=1;\",\"files\":3}}",
     RPC_INVALID_PARAMS, "params.geometry.files: expected an array"},
    {"{\"geometry\":{\"format\":\"geo\",\"content\":\"x=1;\",\"files\":[{\"name\":\"a/b.geo\","
     "\"content\":\"y=1;\"}]}}", RPC_INVALID_PARAMS,
     "params.geometry.files[0].name: 'a/b.geo' names a folder"},
    {"{\"geometry\":{\"format\":\"geo\",\"content\":\"x=1;\",\"files\":[{\"content\":\"y\"}]}}",
     RPC_INVALID_PARAMS, "params.geometry.files[0].name"},
    {"{\"geometry\":{\"format\":\"geo\",\"content\":\"x=1;\",\"files\":[{\"name\":\"a.geo\","
     "\"content\":\"1\"},{\"name\":\"a.geo\",\"content\":\"2\"}]}}", RPC_INVALID_PARAMS,
     "params.geometry.files[1].name: the bundle already has a file named 'a.geo'"},
    {"{\"geometry\":{\"format\":\"geo\",\"content\":\"x=1;\",\"files\":[{\"name\":"
     "\"geometry.geo\",\"content\":\"1\"}]}}", RPC_INVALID_PARAMS,
     "params.geometry.files[0].name: the bundle already has a file named 'geometry.geo'"},
    {"{\"geometry\":{\"format\":\"geo\",\"name\":\"m.txt\",\"content\":\"x=1;\",\"files\":"
     "[{\"name\":\"a.geo\",\"content\":\"1\"}]}}", RPC_INVALID_PARAMS,
     "params.geometry.name: 'm.txt' does not end in .geo"},
    {"{\"geometry\":{\"format\":\"geo\",\"name\":\"../m.geo\",\"content\":\"x=1;\"}}",
     RPC_INVALID_PARAMS, "params.geometry.name: expected a plain file name"},
    {"{\"geometry\":{\"format\":\"step\",\"content\":\"x\",\"files\":[{\"name\":\"a.geo\","
     "\"content\":\"1\"}]}}", RPC_INVALID_PARAMS, "params.geometry.files: only a .geo script"},
    {"{\"geometry\":{\"format\":\"geo\",\"content\":\"// twenty bytes....\",\"files\":[{"
     "\"name\":\"a.geo\",\"content\":\"// twenty bytes....\"}]}}", RPC_LIMIT_EXCEEDED,
     "params.geometry.files[0].content: 19 bytes with the bundle's other 19 bytes exceeds"},
    {"{\"geometry\":{\"format\":\"geo\",\"content\":\"x=1;\",\"files\":[{\"name\":\"s.geo\","
     "\"path\":\"%/secret.geo\"}]}}", RPC_INVALID_PARAMS,
     "params.geometry.files[0].path: '"},
    {"{\"geometry\":{\"format\":\"geo\",\"content\":\"Merge \\\"../a.geo\\\";\",\"files\":[{"
     "\"name\":\"a.geo\",\"content\":\"x=1;\"}]}}", RPC_INVALID_GEOMETRY,
     "params.geometry: geometry.geo, line 1: Merge \"../a.geo\": not a file of the bundle"},
    {"{\"adapter\":\"netgen\",\"geometry\":{\"format\":\"in2d\",\"content\":\"x\",\"files\":"
     "[{\"name\":\"a.geo\",\"content\":\"1\"}]}}", RPC_INVALID_PARAMS,
     "params.geometry.files: only a .geo script names other files (the main file here is in2d)"},
};

Test(jobspec, refusals_table)
{
    for (size_t i = 0; i < sizeof refusals / sizeof refusals[0]; i++) {
        struct jobspec js = {0};
        struct rpc_error e;
        int rc = validate(refusals[i].params, &js, &e, 32);
        cr_expect_eq(rc, -1, "case %zu accepted", i);
        if (rc == 0) {
            jobspec_free(&js);
            continue;
        }
        cr_expect_eq(e.code, refusals[i].code, "case %zu: code %d: %s", i, e.code, e.message);
        cr_expect(strstr(e.message, refusals[i].frag) != NULL, "case %zu: '%s'", i, e.message);
        cr_expect_null(js.spec);
    }
}

Test(jobspec, defaults_are_filled_in)
{
    struct jobspec js;
    struct rpc_error e;
    cr_assert_eq(validate("{" GEO "}", &js, &e, 0), 0, "%s", e.message);
    json_t *s = js.spec;
    cr_expect_str_eq(json_string_value(json_object_get(s, "project")), "default");
    cr_expect_str_eq(json_string_value(json_object_get(s, "adapter")), "gmsh");
    cr_expect_str_eq(json_string_value(json_object_get(s, "mesher_version")), "4.8.4");
    cr_expect_eq(json_integer_value(json_object_get(s, "seed")), 0);
    cr_expect_eq(json_integer_value(json_object_get(s, "priority")), 0);
    /* recommended without a list: every bounded parameter (MeshSizeMax's 0..1e22 is not) */
    json_t *vars = json_object_get(s, "variables");
    cr_expect_eq(json_array_size(vars), 4);
    cr_expect_str_eq(json_string_value(json_object_get(json_array_get(vars, 0), "name")),
                     "Mesh.MeshSizeFactor");
    cr_expect_eq(json_integer_value(json_object_get(json_array_get(vars, 0), "bits")), 8);
    cr_expect_eq(json_integer_value(json_object_get(json_array_get(vars, 1), "bits")), 5,
                 "Smoothing 0..20 needs 5 bits");
    cr_expect_eq(json_integer_value(json_object_get(json_array_get(vars, 2), "bits")), 2,
                 "4 algorithms need 2 bits");
    cr_expect_eq(json_integer_value(json_object_get(json_array_get(vars, 3), "bits")), 1);
    /* every other parameter is fixed at its default */
    json_t *fixed = json_object_get(s, "fixed");
    cr_expect_eq(json_object_size(fixed), 1);
    cr_expect_float_eq(json_number_value(json_object_get(fixed, "Mesh.MeshSizeMax")), 1e22, 1);
    /* the guided preset, spelled out */
    json_t *ga = json_object_get(s, "ga");
    struct ga_config guided;
    cr_assert_eq(ga_config_preset("guided", &guided), 0);
    cr_expect_str_eq(json_string_value(json_object_get(ga, "preset")), "guided");
    cr_expect_eq(json_integer_value(json_object_get(ga, "initial_population")),
                 (json_int_t)guided.initial_population);
    cr_expect_eq(json_integer_value(json_object_get(ga, "population")),
                 (json_int_t)guided.population);
    cr_expect_eq(json_integer_value(json_object_get(ga, "max_iterations")),
                 (json_int_t)guided.max_iterations);
    cr_expect_eq(json_integer_value(json_object_get(ga, "guided")), (json_int_t)guided.guided);
    cr_expect_gt(guided.guided, 0);
    cr_expect_str_eq(json_string_value(json_object_get(ga, "surrogate")), "gp");
    cr_expect_str_eq(json_string_value(json_object_get(ga, "selection")), "roulette");
    cr_expect(json_is_boolean(json_object_get(ga, "stratified")));
    /* metric defaults */
    json_t *m = json_object_get(s, "metric");
    cr_expect(json_is_null(json_object_get(m, "size")));
    cr_expect_float_eq(json_number_value(json_object_get(json_object_get(m, "weights"),
                                                         "invalid")), 10, 0);
    /* geometry: bytes kept for the daemon, described in the spec */
    json_t *g = json_object_get(s, "geometry");
    cr_expect_str_eq(json_string_value(json_object_get(g, "source")), "content");
    cr_expect_eq(json_integer_value(json_object_get(g, "bytes")), 17);
    cr_expect_eq(js.geometry_len, 17);
    cr_expect(!memcmp(js.geometry, "Point(1)={0,0,0};", 17));
    cr_expect_null(js.geometry_path);
    jobspec_free(&js);
}

/* The oversize limit: 1.5 S when a size is given without max_edge, resolved in the spec;
 * {"relative": r} is r S; null turns it off; a number stays. */
Test(jobspec, max_edge_defaults_and_resolution)
{
    static const struct {
        const char *metric;
        double max_edge; /* 0: null in the spec */
    } cases[] = {
        {"{\"size\":0.2}", 0.3},
        {"{\"max_edge\":{\"relative\":2},\"size\":0.2}", 0.4},
        {"{\"size\":0.2,\"max_edge\":null}", 0},
        {"{\"size\":0.2,\"max_edge\":0.25}", 0.25},
        {"{\"max_edge\":0.25}", 0.25},
        {"{}", 0},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char text[512];
        struct jobspec js;
        struct rpc_error e;
        snprintf(text, sizeof text, "{" GEO ",\"metric\":%s}", cases[i].metric);
        cr_assert_eq(validate(text, &js, &e, 0), 0, "%s: %s", cases[i].metric, e.message);
        json_t *me = json_object_get(json_object_get(js.spec, "metric"), "max_edge");
        if (cases[i].max_edge > 0)
            cr_expect_float_eq(json_number_value(me), cases[i].max_edge, 1e-12, "%s",
                               cases[i].metric);
        else
            cr_expect(json_is_null(me), "%s", cases[i].metric);
        /* the resolved spec validates to itself: resuming a job keeps its limit */
        json_t *again = json_pack("{s:O}", "metric", json_object_get(js.spec, "metric"));
        struct metric_settings ms;
        char err[256];
        metric_settings_default(&ms);
        cr_expect_eq(metric_settings_from_json(json_object_get(again, "metric"), &ms, err,
                                               sizeof err), 0, "%s", err);
        cr_expect_float_eq(ms.max_edge, cases[i].max_edge, 1e-12, "%s", cases[i].metric);
        cr_expect_float_eq(ms.max_span_deg, 22.5, 0);
        json_decref(again);
        jobspec_free(&js);
    }
}

static const struct {
    const char *preset;
    long init, pop, iters;
    double crossover, mutation;
} presets[] = {
    {"fast", 20, 10, 50, 1.0, 0.001},
    {"medium", 40, 20, 90, 1.0, 0.001},
    {"slow", 60, 30, 400, 0.8, 0.05},
};

Test(jobspec, presets_expand_to_table_1)
{
    for (size_t i = 0; i < sizeof presets / sizeof presets[0]; i++) {
        char text[256];
        struct jobspec js;
        struct rpc_error e;
        snprintf(text, sizeof text, "{" GEO ",\"ga\":{\"preset\":\"%s\"}}", presets[i].preset);
        cr_assert_eq(validate(text, &js, &e, 0), 0, "%s", e.message);
        json_t *ga = json_object_get(js.spec, "ga");
        cr_expect_str_eq(json_string_value(json_object_get(ga, "preset")), presets[i].preset);
        cr_expect_eq(json_integer_value(json_object_get(ga, "initial_population")),
                     presets[i].init);
        cr_expect_eq(json_integer_value(json_object_get(ga, "population")), presets[i].pop);
        cr_expect_eq(json_integer_value(json_object_get(ga, "max_iterations")),
                     presets[i].iters);
        cr_expect_float_eq(json_number_value(json_object_get(ga, "crossover")),
                           presets[i].crossover, 1e-12);
        cr_expect_float_eq(json_number_value(json_object_get(ga, "mutation")),
                           presets[i].mutation, 1e-12);
        jobspec_free(&js);
    }
}

Test(jobspec, overrides_variables_fixed_and_ga_round_trip)
{
    struct jobspec js;
    struct rpc_error e;
    cr_assert_eq(validate("{\"project\":\"wing-2\",\"seed\":12,\"priority\":-3," GEO ","
                          "\"variables\":[{\"name\":\"Mesh.MeshSizeFactor\",\"min\":0.2,"
                          "\"max\":2,\"bits\":6},{\"name\":\"Mesh.Algorithm\",\"values\":[1,6,8]},"
                          "{\"name\":\"Mesh.RecombineAll\"}],"
                          "\"fixed\":{\"Mesh.Smoothing\":5,\"Mesh.MeshSizeMax\":{\"relative\":3}},"
                          "\"ga\":{\"preset\":\"medium\",\"overrides\":{\"population\":7,"
                          "\"selection\":\"tournament\",\"tournament_size\":3,"
                          "\"max_iterations\":0,\"stratified\":false}},"
                          "\"metric\":{\"size\":0.5}}",
                          &js, &e, 0),
              0, "%s", e.message);
    json_t *s = js.spec;
    cr_expect_str_eq(json_string_value(json_object_get(s, "project")), "wing-2");
    cr_expect_eq(json_integer_value(json_object_get(s, "seed")), 12);
    cr_expect_eq(json_integer_value(json_object_get(s, "priority")), -3);
    json_t *fixed = json_object_get(s, "fixed");
    cr_expect_eq(json_integer_value(json_object_get(fixed, "Mesh.Smoothing")), 5);
    cr_expect_float_eq(json_number_value(json_object_get(fixed, "Mesh.MeshSizeMax")), 1.5,
                       1e-12, "relative 3 x size 0.5");
    cr_expect_eq(json_object_size(fixed), 2);

    struct ga_var vars[JOBSPEC_MAX_VARIABLES];
    struct ga_config cfg;
    size_t n;
    cr_assert_eq(jobspec_ga_space(s, vars, JOBSPEC_MAX_VARIABLES, &n), 0);
    cr_expect_eq(n, 3);
    cr_expect_eq(vars[0].type, GA_REAL);
    cr_expect_float_eq(vars[0].min, 0.2, 0);
    cr_expect_eq(vars[0].bits, 6);
    cr_expect_eq(vars[1].type, GA_CATEGORICAL);
    cr_expect_eq(vars[1].nvalues, 3);
    cr_expect_eq(vars[2].type, GA_BOOL);
    cr_assert_eq(jobspec_ga_config(s, &cfg), 0);
    cr_expect_eq(cfg.initial_population, 40);
    cr_expect_eq(cfg.population, 7);
    cr_expect_eq(cfg.selection, GA_TOURNAMENT);
    cr_expect_eq(cfg.tournament_size, 3);
    cr_expect_eq(cfg.max_iterations, 0);
    cr_expect_eq(cfg.stratified, 0);
    struct ga_space space = {vars, n};
    char err[256];
    struct ga *ga = ga_new(&space, &cfg, 12, err, sizeof err);
    cr_expect_not_null(ga, "%s", err);
    ga_free(ga);

    double values[3];
    cr_expect_eq(jobspec_default_values(s, values), 0);
    cr_expect_float_eq(values[0], 1, 0);
    cr_expect_float_eq(values[1], 1, 0, "algorithm 6 is index 1 of [1, 6, 8]");
    cr_expect_float_eq(values[2], 0, 0);
    values[1] = 2;
    json_t *p = jobspec_params(s, values);
    cr_assert_not_null(p);
    cr_expect_eq(json_object_size(p), 5, "every parameter of the space");
    cr_expect_eq(json_integer_value(json_object_get(p, "Mesh.Algorithm")), 8);
    cr_expect_eq(json_integer_value(json_object_get(p, "Mesh.Smoothing")), 5);
    json_decref(p);
    jobspec_free(&js);
}

Test(jobspec, adapter_recommended_list_and_path_geometry)
{
    struct jobspec js;
    struct rpc_error e;
    cr_assert_eq(validate("{\"adapter\":\"netgen\",\"geometry\":{\"path\":\"@/sub/../part.geo\","
                          "\"format\":\"in2d\"}}", &js, &e, 0),
                 0, "%s", e.message);
    json_t *vars = json_object_get(js.spec, "variables");
    cr_expect_eq(json_array_size(vars), 1);
    cr_expect_float_eq(json_number_value(json_object_get(json_array_get(vars, 0), "max")), 0.9,
                       0);
    cr_expect_eq(json_is_true(json_object_get(json_object_get(js.spec, "fixed"), "quad")), 0);
    cr_expect_eq(json_integer_value(json_object_get(json_object_get(js.spec, "fixed"), "quad")),
                 1);
    char want[PATH_MAX + 16];
    char real[PATH_MAX];
    cr_assert_not_null(realpath(allowed, real));
    snprintf(want, sizeof want, "%s/part.geo", real);
    cr_expect_str_eq(js.geometry_path, want);
    cr_expect_eq(js.geometry_len, 22);
    cr_assert_not_null(js.geometry, "a path's bytes are read at validation");
    cr_expect(!memcmp(js.geometry, "Point(1) = {0, 0, 0};\n", 22));
    jobspec_free(&js);

    /* format from the extension; base64 decoding */
    cr_assert_eq(validate("{\"geometry\":{\"path\":\"@/part.geo\"}}", &js, &e, 0), 0, "%s",
                 e.message);
    cr_expect_str_eq(json_string_value(json_object_get(json_object_get(js.spec, "geometry"),
                                                       "format")), "geo");
    jobspec_free(&js);
    cr_assert_eq(validate("{\"geometry\":{\"format\":\"step\",\"content_base64\":\"AAEC/w==\"}}",
                          &js, &e, 0), 0, "%s", e.message);
    cr_expect_eq(js.geometry_len, 4);
    cr_expect(!memcmp(js.geometry, "\x00\x01\x02\xff", 4));
    jobspec_free(&js);
}

/* What is checked is what is stored: the file behind an allowed path is read through the
 * descriptor that passed the checks, once, so replacing it afterwards (or swapping it for a
 * link to a file outside) changes nothing the job holds. */
Test(jobspec, a_path_is_read_once_when_it_is_checked)
{
    struct jobspec js;
    struct rpc_error e;
    char path[PATH_MAX + 32], target[PATH_MAX + 32];
    FILE *f;
    snprintf(path, sizeof path, "%s/swap.geo", allowed);
    cr_assert_not_null(f = fopen(path, "w"));
    fputs("Point(3) = {0, 1, 0};\n", f);
    fclose(f);
    cr_assert_eq(validate("{\"geometry\":{\"path\":\"@/swap.geo\"}}", &js, &e, 0), 0, "%s",
                 e.message);
    cr_assert_eq(unlink(path), 0);
    snprintf(target, sizeof target, "%s/secret.geo", outside);
    cr_assert_eq(symlink(target, path), 0);
    cr_assert_not_null(js.geometry);
    cr_expect_eq(js.geometry_len, 22);
    cr_expect(!memcmp(js.geometry, "Point(3) = {0, 1, 0};\n", 22), "%.*s",
              (int)js.geometry_len, js.geometry);
    jobspec_free(&js);
}

/* A FIFO under an allowed name is refused without blocking: open does not wait for a
 * writer, and the descriptor is not a regular file. */
Test(jobspec, a_fifo_is_refused_at_once, .timeout = 10)
{
    struct jobspec js;
    struct rpc_error e;
    char path[PATH_MAX + 32];
    snprintf(path, sizeof path, "%s/pipe.geo", allowed);
    cr_assert_eq(mkfifo(path, 0600), 0);
    cr_expect_eq(validate("{\"geometry\":{\"path\":\"@/pipe.geo\"}}", &js, &e, 0), -1);
    cr_expect(strstr(e.message, "is not a regular file"), "%s", e.message);
}

Test(jobspec, no_allowed_dirs_refuses_every_path)
{
    struct jobspec_limits lim = {0, NULL, 0};
    struct jobspec js;
    struct rpc_error e;
    json_t *p = json_pack("{s:{s:s}}", "geometry", "path", "/etc/hostname");
    cr_expect_eq(jobspec_validate(p, adapters, &lim, &js, &e), -1);
    cr_expect(strstr(e.message, "outside the allowed geometry directories"), "%s", e.message);
    json_decref(p);
}

Test(jobspec, recommended_for_adapters_list)
{
    struct rpc_error e;
    json_t *r = jobspec_recommended(json_object_get(adapters, "netgen"), &e);
    cr_assert_not_null(r, "%s", e.message);
    cr_expect_eq(json_array_size(r), 1);
    json_decref(r);
    json_t *bad = json_pack("{s:[]}", "parameters");
    cr_expect_null(jobspec_recommended(bad, &e));
    cr_expect_eq(e.code, RPC_INTERNAL_ERROR);
    json_decref(bad);
}

Test(jobspec, warm_start_and_guided_preset_normalized)
{
    struct jobspec js;
    struct rpc_error e;
    cr_assert_eq(validate("{" GEO "}", &js, &e, 0), 0, "%s", e.message);
    cr_expect(json_is_array(json_object_get(js.spec, "warm_start")));
    cr_expect_eq(json_array_size(json_object_get(js.spec, "warm_start")), 0);
    jobspec_free(&js);
    cr_assert_eq(validate("{" GEO ",\"warm_start\":[7,3],\"ga\":{\"preset\":\"guided\"}}", &js, &e,
                          0),
                 0, "%s", e.message);
    json_t *w = json_object_get(js.spec, "warm_start");
    cr_expect(json_array_size(w) == 2 && json_integer_value(json_array_get(w, 0)) == 7 &&
              json_integer_value(json_array_get(w, 1)) == 3);
    struct ga_config cfg, want;
    cr_assert_eq(jobspec_ga_config(js.spec, &cfg), 0);
    cr_assert_eq(ga_config_preset("guided", &want), 0);
    cr_expect_gt(want.guided, 0);
    cr_expect_eq(cfg.guided, want.guided);
    cr_expect_eq(cfg.initial_population, want.initial_population);
    jobspec_free(&js);
}

/* The ranking of guided breeding is a setting: "surrogate" resolves into the spec, reaches
 * the GA, and a spec stored before it existed gets the Parzen ranking. */
Test(jobspec, surrogate_setting_reaches_the_ga)
{
    struct jobspec js;
    struct rpc_error e;
    struct ga_config cfg;
    cr_assert_eq(validate("{" GEO ",\"ga\":{\"overrides\":{\"surrogate\":\"gp\"}}}", &js, &e, 0),
                 0, "%s", e.message);
    cr_expect_str_eq(json_string_value(json_object_get(json_object_get(js.spec, "ga"),
                                                       "surrogate")), "gp");
    cr_assert_eq(jobspec_ga_config(js.spec, &cfg), 0);
    cr_expect_eq(cfg.surrogate, GA_SURROGATE_GP);
    json_object_del(json_object_get(js.spec, "ga"), "surrogate");
    cr_assert_eq(jobspec_ga_config(js.spec, &cfg), 0);
    cr_expect_eq(cfg.surrogate, GA_SURROGATE_PARZEN);
    jobspec_free(&js);
    cr_assert_eq(validate("{" GEO ",\"ga\":{\"overrides\":{\"surrogate\":\"forest\"}}}", &js, &e,
                          0),
                 -1);
    cr_expect(strstr(e.message, "surrogate") != NULL, "%s", e.message);
}

/* How the GP picks is a setting too: "acquisition" resolves into the spec (the guided
 * preset's "climb" by default, "pool" on request), reaches the GA, and a spec stored before
 * it existed gets the pool's ranking. */
Test(jobspec, acquisition_setting_reaches_the_ga)
{
    struct jobspec js;
    struct rpc_error e;
    struct ga_config cfg;
    cr_assert_eq(validate("{" GEO ",\"ga\":{\"overrides\":{\"acquisition\":\"pool\"}}}",
                          &js, &e, 0),
                 0, "%s", e.message);
    cr_expect_str_eq(json_string_value(json_object_get(json_object_get(js.spec, "ga"),
                                                       "acquisition")), "pool");
    jobspec_free(&js);
    cr_assert_eq(validate("{" GEO "}", &js, &e, 0), 0, "%s", e.message);
    cr_expect_str_eq(json_string_value(json_object_get(json_object_get(js.spec, "ga"),
                                                       "acquisition")), "climb");
    cr_assert_eq(jobspec_ga_config(js.spec, &cfg), 0);
    cr_expect_eq(cfg.acquisition, GA_ACQUISITION_CLIMB);
    json_object_del(json_object_get(js.spec, "ga"), "acquisition");
    cr_assert_eq(jobspec_ga_config(js.spec, &cfg), 0);
    cr_expect_eq(cfg.acquisition, GA_ACQUISITION_POOL);
    jobspec_free(&js);
    cr_assert_eq(validate("{" GEO ",\"ga\":{\"overrides\":{\"acquisition\":\"anneal\"}}}",
                          &js, &e, 0),
                 -1);
    cr_expect(strstr(e.message, "acquisition") != NULL, "%s", e.message);
}

/* The endgame and the trust region are settings too: they resolve into the spec (the
 * guided preset's values by default), reach the GA, a spec stored before they existed gets
 * both off, and values out of range are refused. */
Test(jobspec, endgame_and_trust_region_reach_the_ga)
{
    struct jobspec js;
    struct rpc_error e;
    struct ga_config cfg, preset;
    cr_assert_eq(validate("{" GEO ",\"ga\":{\"overrides\":{\"endgame\":0.25,"
                          "\"trust_region\":true}}}",
                          &js, &e, 0),
                 0, "%s", e.message);
    const json_t *ga = json_object_get(js.spec, "ga");
    cr_expect_eq(json_number_value(json_object_get(ga, "endgame")), 0.25);
    cr_expect(json_is_true(json_object_get(ga, "trust_region")));
    cr_assert_eq(jobspec_ga_config(js.spec, &cfg), 0);
    cr_expect_eq(cfg.endgame, 0.25);
    cr_expect_eq(cfg.trust_region, 1);
    jobspec_free(&js);
    cr_assert_eq(validate("{" GEO "}", &js, &e, 0), 0, "%s", e.message);
    cr_assert_eq(ga_config_preset("guided", &preset), 0);
    cr_assert_eq(jobspec_ga_config(js.spec, &cfg), 0);
    cr_expect_eq(cfg.endgame, preset.endgame);
    cr_expect_eq(cfg.trust_region, preset.trust_region);
    json_object_del(json_object_get(js.spec, "ga"), "endgame");
    json_object_del(json_object_get(js.spec, "ga"), "trust_region");
    cr_assert_eq(jobspec_ga_config(js.spec, &cfg), 0);
    cr_expect_eq(cfg.endgame, 0);
    cr_expect_eq(cfg.trust_region, 0);
    jobspec_free(&js);
    cr_assert_eq(validate("{" GEO ",\"ga\":{\"overrides\":{\"endgame\":0.95}}}", &js, &e,
                          0),
                 -1);
    cr_expect(strstr(e.message, "endgame") != NULL, "%s", e.message);
    cr_assert_eq(validate("{" GEO ",\"ga\":{\"overrides\":{\"trust_region\":1}}}", &js, &e,
                          0),
                 -1);
    cr_expect(strstr(e.message, "trust_region") != NULL, "%s", e.message);
}

/* The held sweep, the inert-clone prediction and the global picks' box are settings too:
 * they resolve into the spec, reach the GA, a spec stored before they existed gets the
 * climbed sweep, no prediction and no box, and values of the wrong kind are refused. */
Test(jobspec, sweep_inert_and_global_box_reach_the_ga)
{
    struct jobspec js;
    struct rpc_error e;
    struct ga_config cfg;
    cr_assert_eq(validate("{" GEO ",\"ga\":{\"overrides\":{\"sweep\":\"hold\","
                          "\"inert\":true,\"global_box\":0.1}}}",
                          &js, &e, 0),
                 0, "%s", e.message);
    const json_t *ga = json_object_get(js.spec, "ga");
    cr_expect_str_eq(json_string_value(json_object_get(ga, "sweep")), "hold");
    cr_expect(json_is_true(json_object_get(ga, "inert")));
    cr_assert_eq(jobspec_ga_config(js.spec, &cfg), 0);
    cr_expect_eq(cfg.sweep, GA_SWEEP_HOLD);
    cr_expect_eq(cfg.inert, 1);
    cr_expect_eq(cfg.global_box, 0.1);
    json_object_del(json_object_get(js.spec, "ga"), "sweep");
    json_object_del(json_object_get(js.spec, "ga"), "inert");
    json_object_del(json_object_get(js.spec, "ga"), "global_box");
    cr_assert_eq(jobspec_ga_config(js.spec, &cfg), 0);
    cr_expect_eq(cfg.sweep, GA_SWEEP_CLIMB);
    cr_expect_eq(cfg.inert, 0);
    cr_expect_eq(cfg.global_box, 0);
    jobspec_free(&js);
    static const char *const bad[][2] = {{"\"sweep\":\"fixed\"", "sweep"},
                                         {"\"inert\":1", "inert"},
                                         {"\"global_box\":1.5", "global_box"}};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        char spec[512];
        snprintf(spec, sizeof spec, "{%s,\"ga\":{\"overrides\":{%s}}}", GEO, bad[i][0]);
        cr_assert_eq(validate(spec, &js, &e, 0), -1, "%s", bad[i][0]);
        cr_expect(strstr(e.message, bad[i][1]) != NULL, "%s", e.message);
    }
}

/* Decoding stored (absolute, resolved) parameters into a job's GA values: strict for the
 * history a job learns from, clamped for a warm start. Variables: relative factor 0.5..2
 * (size 0.1), smoothing 0..10, algorithm [1, 5, 6], recombine. */
Test(jobspec, values_from_stored_params)
{
    static const struct {
        double factor, smoothing, algorithm, recombine;
        int clamp, rc;
        double want[4];
    } cases[] = {
        /* inside: exact */
        {0.1, 3, 5, 1, 0, 0, {1.0, 3, 1, 1}},
        {0.1, 3, 5, 1, 1, 0, {1.0, 3, 1, 1}},
        /* smoothing above its narrowed range; algorithm not in the list */
        {0.1, 14, 6, 0, 0, 1, {0}},
        {0.1, 14, 6, 0, 1, 1, {1.0, 10, 2, 0}},
        {0.1, 3, 2, 0, 1, 1, {1.0, 3, 2, 0}}, /* algorithm 2: not listed -> default 6 */
        /* a factor below the range (0.02 / 0.1 = 0.2), a non-integer smoothing */
        {0.02, 2.5, 1, 0, 1, 1, {0.5, 3, 0, 0}},
        {0.02, 2.5, 1, 0, 0, 1, {0}},
    };
    struct jobspec js;
    struct rpc_error e;
    cr_assert_eq(validate("{" GEO ",\"metric\":{\"size\":0.1},\"variables\":["
                          "{\"name\":\"Mesh.MeshSizeFactor\",\"relative\":true,\"min\":0.5,\"max\":2},"
                          "{\"name\":\"Mesh.Smoothing\",\"max\":10},"
                          "{\"name\":\"Mesh.Algorithm\",\"values\":[1,5,6]},"
                          "{\"name\":\"Mesh.RecombineAll\"}]}",
                          &js, &e, 0),
                 0, "%s", e.message);
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        double x[4] = {-1, -1, -1, -1};
        json_t *p = json_pack("{s:f, s:f, s:f, s:f, s:f}", "Mesh.MeshSizeFactor", cases[i].factor,
                              "Mesh.Smoothing", cases[i].smoothing, "Mesh.Algorithm",
                              cases[i].algorithm, "Mesh.RecombineAll", cases[i].recombine,
                              "Mesh.MeshSizeMax", 1e22);
        int rc = jobspec_values_from_params(js.spec, p, 0.1, cases[i].clamp, x);
        cr_expect_eq(rc, cases[i].rc, "case %zu: rc %d", i, rc);
        if (rc == 0 || cases[i].clamp)
            for (size_t k = 0; k < 4; k++)
                cr_expect_float_eq(x[k], cases[i].want[k], 1e-12, "case %zu value %zu: %g", i, k,
                                   x[k]);
        json_decref(p);
    }
    /* A variable missing from the stored set: strict refuses, clamped takes the default. */
    {
        double x[4];
        json_t *p = json_pack("{s:f, s:f}", "Mesh.MeshSizeFactor", 0.15, "Mesh.Algorithm", 1.0);
        cr_expect_eq(jobspec_values_from_params(js.spec, p, 0.1, 0, x), 1);
        cr_expect_eq(jobspec_values_from_params(js.spec, p, 0.1, 1, x), 1);
        cr_expect_float_eq(x[0], 1.5, 1e-12);
        cr_expect_float_eq(x[1], 1, 0); /* smoothing's default */
        cr_expect_float_eq(x[2], 0, 0);
        cr_expect_float_eq(x[3], 0, 0);
        cr_expect_eq(jobspec_values_from_params(js.spec, json_null(), 0.1, 1, x), -1);
        json_decref(p);
    }
    jobspec_free(&js);
}

/* A bundle's spec: the main file's name from its path, the files by name without their
 * content; its bytes (the geometry's identity) the same for the same files in any order and
 * different when one file differs. */
Test(jobspec, a_bundle_is_one_geometry_of_all_its_files)
{
    static const char *const specs[] = {
        "{\"geometry\":{\"path\":\"@/part.geo\",\"files\":[{\"name\":\"z.geo\",\"content\":"
        "\"x = 1;\"},{\"name\":\"bg.msh\",\"path\":\"@/part.msh\"}]}}",
        "{\"geometry\":{\"path\":\"@/part.geo\",\"files\":[{\"name\":\"bg.msh\",\"path\":"
        "\"@/part.msh\"},{\"name\":\"z.geo\",\"content\":\"x = 1;\"}]}}",
        "{\"geometry\":{\"path\":\"@/part.geo\",\"files\":[{\"name\":\"bg.msh\",\"path\":"
        "\"@/part.msh\"},{\"name\":\"z.geo\",\"content\":\"x = 2;\"}]}}",
    };
    struct jobspec js[3];
    struct rpc_error e;
    for (int i = 0; i < 3; i++)
        cr_assert_eq(validate(specs[i], &js[i], &e, 0), 0, "%d: %s", i, e.message);
    const json_t *g = json_object_get(js[0].spec, "geometry");
    cr_expect_str_eq(json_string_value(json_object_get(g, "name")), "part.geo");
    cr_expect_str_eq(jobspec_geometry_file_format(g), "bundle");
    const json_t *files = json_object_get(g, "files");
    cr_assert_eq(json_array_size(files), 2);
    cr_expect_str_eq(json_string_value(json_object_get(json_array_get(files, 0), "name")),
                     "bg.msh");
    cr_expect_str_eq(json_string_value(json_object_get(json_array_get(files, 0), "source")),
                     "path");
    cr_expect_null(json_object_get(json_array_get(files, 1), "content"));
    cr_expect(json_equal(g, json_object_get(js[1].spec, "geometry")));
    cr_expect(js[0].geometry_len == js[1].geometry_len &&
              !memcmp(js[0].geometry, js[1].geometry, js[0].geometry_len));
    cr_expect(js[0].geometry_len != js[2].geometry_len ||
              memcmp(js[0].geometry, js[2].geometry, js[0].geometry_len) != 0);
    for (int i = 0; i < 3; i++)
        jobspec_free(&js[i]);
}
