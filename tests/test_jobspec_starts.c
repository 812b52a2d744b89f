/* test_jobspec_starts.c: proto/jobspec_starts.c — a job's start designs: the adapter's for the
 * guided preset and none for the paper's, given ones checked like "fixed" with every refusal
 * naming its field, a study's none, and a start turned into the GA values it seeds. */
#include <criterion/criterion.h>
#include <stdio.h>
#include <string.h>

#include "../proto/jobspec.h"
#include "../proto/studyspec.h"
#include "support/adapters_fixture.h"

#define GEO "\"geometry\":{\"format\":\"geo\",\"content\":\"Point(1)={0,0,0};\"}"

static json_t *adapters;

static void setup(void)
{
    adapters = json_loads(test_adapters_json, 0, NULL);
    cr_assert_not_null(adapters);
}

static void teardown(void)
{
    json_decref(adapters);
}

TestSuite(jobspec_starts, .init = setup, .fini = teardown);

/* job.submit params (JSON text) as the daemon validates them, a study split off first. */
static int validate(const char *text, struct jobspec *js, struct rpc_error *e)
{
    struct jobspec_limits lim = {0};
    json_error_t jerr;
    json_t *params = json_loads(text, 0, &jerr), *jp = NULL, *study = NULL;
    int rc;
    cr_assert_not_null(params, "bad test JSON: %s: %s", text, jerr.text);
    memset(e, 0, sizeof *e);
    memset(js, 0, sizeof *js);
    rc = studyspec_split(params, &jp, &study, e);
    if (rc == 0)
        rc = jobspec_validate(jp, adapters, &lim, js, e);
    if (rc == 0 && study) {
        rc = studyspec_attach(js->spec, study, e);
        study = NULL;
        if (rc < 0)
            jobspec_free(js);
    }
    json_decref(study);
    json_decref(jp);
    json_decref(params);
    return rc;
}

/* The spec's "starts" as compact sorted JSON (a new string) */
static char *starts_of(const char *text)
{
    struct jobspec js;
    struct rpc_error e;
    char *out;
    cr_assert_eq(validate(text, &js, &e), 0, "%s: %s", text, e.message);
    out = json_dumps(json_object_get(js.spec, "starts"), JSON_COMPACT | JSON_SORT_KEYS);
    cr_assert_not_null(out, "%s: no starts in the spec", text);
    jobspec_free(&js);
    return out;
}

static const struct {
    const char *params, *want;
} resolved[] = {
    /* guided (the default): the adapter's, less the one naming a parameter it lacks */
    {"{" GEO ",\"metric\":{\"size\":0.1}}",
     "[{\"Mesh.Algorithm\":5,\"Mesh.MeshSizeMax\":{\"relative\":1.2},\"Mesh.Smoothing\":4},"
     "{\"Mesh.Algorithm\":1,\"Mesh.RecombineAll\":1}]"},
    {"{" GEO ",\"metric\":{\"size\":0.1},\"starts\":null,\"ga\":{\"preset\":\"guided\"}}",
     "[{\"Mesh.Algorithm\":5,\"Mesh.MeshSizeMax\":{\"relative\":1.2},\"Mesh.Smoothing\":4},"
     "{\"Mesh.Algorithm\":1,\"Mesh.RecombineAll\":1}]"},
    /* without a size a relative length leaves the start, the rest stays */
    {"{" GEO "}", "[{\"Mesh.Algorithm\":5,\"Mesh.Smoothing\":4},"
                  "{\"Mesh.Algorithm\":1,\"Mesh.RecombineAll\":1}]"},
    /* a size that puts the relative length beyond its range: the same */
    {"{" GEO ",\"metric\":{\"size\":1e300}}",
     "[{\"Mesh.Algorithm\":5,\"Mesh.Smoothing\":4},{\"Mesh.Algorithm\":1,\"Mesh.RecombineAll\":1}]"},
    /* the paper's presets stay the paper's algorithm */
    {"{" GEO ",\"metric\":{\"size\":0.1},\"ga\":{\"preset\":\"fast\"}}", "[]"},
    {"{" GEO ",\"ga\":{\"preset\":\"medium\"}}", "[]"},
    {"{" GEO ",\"ga\":{\"preset\":\"slow\"}}", "[]"},
    {"{" GEO ",\"ga\":{\"preset\":\"paper-fast\"}}", "[]"},
    {"{" GEO ",\"ga\":{\"preset\":\"paper-slow\"}}", "[]"},
    /* an adapter without starts */
    {"{" GEO ",\"adapter\":\"netgen\",\"geometry\":{\"format\":\"in2d\",\"content\":\"x\"}}",
     "[]"},
    /* off */
    {"{" GEO ",\"starts\":[]}", "[]"},
    /* given: normalized like "fixed" (a bool as 0/1, also_accepted values, relative kept),
     * with any preset */
    {"{" GEO ",\"metric\":{\"size\":0.1},\"starts\":[{\"Mesh.Algorithm\":8,"
     "\"Mesh.MeshSizeFactor\":{\"relative\":0.5},\"Mesh.RecombineAll\":false},{}]}",
     "[{\"Mesh.Algorithm\":8,\"Mesh.MeshSizeFactor\":{\"relative\":0.5},"
     "\"Mesh.RecombineAll\":0},{}]"},
    {"{" GEO ",\"ga\":{\"preset\":\"fast\"},\"starts\":[{\"Mesh.Smoothing\":3}]}",
     "[{\"Mesh.Smoothing\":3}]"},
    /* a study meshes its grid: none, whatever the adapter has */
    {"{" GEO ",\"metric\":{\"size\":0.1},\"study\":{\"x\":{\"name\":\"Mesh.Smoothing\","
     "\"min\":0,\"max\":4,\"steps\":3},\"y\":{\"name\":\"Mesh.RecombineAll\"}}}",
     "[]"},
};

Test(jobspec_starts, resolved_by_preset_given_off_and_for_a_study)
{
    for (size_t i = 0; i < sizeof resolved / sizeof resolved[0]; i++) {
        char *got = starts_of(resolved[i].params);
        cr_expect_str_eq(got, resolved[i].want, "case %zu", i);
        free(got);
    }
}

static const struct {
    const char *params, *field, *frag;
} refusals[] = {
    {"{" GEO ",\"starts\":{}}", "params.starts",
     "params.starts: expected an array of at most 16 parameter objects"},
    {"{" GEO ",\"starts\":[{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}]}", "params.starts",
     "params.starts: expected an array of at most 16"},
    {"{" GEO ",\"starts\":[{},3]}", "params.starts[1]",
     "params.starts[1]: expected an object {parameter: value}"},
    {"{" GEO ",\"starts\":[{},{\"Mesh.Algorithm\":4}]}", "params.starts[1].Mesh.Algorithm",
     "params.starts[1].Mesh.Algorithm: 4 is not one of its values"},
    {"{" GEO ",\"starts\":[{\"Mesh.Colour\":1}]}", "params.starts[0].Mesh.Colour",
     "params.starts[0].Mesh.Colour: unknown parameter for adapter gmsh"},
    {"{" GEO ",\"starts\":[{\"Mesh.MeshSizeMax\":{\"relative\":1.2}}]}",
     "params.starts[0].Mesh.MeshSizeMax",
     "params.starts[0].Mesh.MeshSizeMax: a relative size needs metric.size"},
    {"{" GEO ",\"metric\":{\"size\":0.1},\"starts\":[{\"Mesh.Smoothing\":{\"relative\":2}}]}",
     "params.starts[0].Mesh.Smoothing", "not a length, cannot be relative"},
    {"{" GEO ",\"starts\":[{\"Mesh.Smoothing\":21}]}", "params.starts[0].Mesh.Smoothing",
     "params.starts[0].Mesh.Smoothing: "},
    {"{" GEO ",\"starts\":[{\"Mesh.RecombineAll\":\"yes\"}]}",
     "params.starts[0].Mesh.RecombineAll", "expected true or false"},
    {"{" GEO ",\"starts\":[],\"study\":{\"x\":{\"name\":\"Mesh.Smoothing\",\"min\":0,"
     "\"max\":4,\"steps\":3},\"y\":{\"name\":\"Mesh.RecombineAll\"}}}",
     "params.starts", "params.starts: a study meshes its grid, it has no generation to seed"},
};

Test(jobspec_starts, refusals_name_the_field)
{
    for (size_t i = 0; i < sizeof refusals / sizeof refusals[0]; i++) {
        struct jobspec js;
        struct rpc_error e;
        int rc = validate(refusals[i].params, &js, &e);
        cr_expect_eq(rc, -1, "case %zu accepted", i);
        if (rc == 0) {
            jobspec_free(&js);
            continue;
        }
        cr_expect_eq(e.code, RPC_INVALID_PARAMS, "case %zu: code %d: %s", i, e.code, e.message);
        cr_expect_str_eq(e.field, refusals[i].field, "case %zu: %s", i, e.message);
        cr_expect(strstr(e.message, refusals[i].frag) != NULL, "case %zu: '%s'", i, e.message);
        cr_expect_null(js.spec);
    }
}

/* A start as the GA values it seeds: relative lengths against the job's own size, clamped
 * into the variables' ranges, unset variables at their defaults, parameters that are no
 * variable ignored. Variables: MeshSizeMax 0.67..1.5 S (size 0.1), smoothing 0..10,
 * algorithm [1, 5, 6], recombine. */
Test(jobspec_starts, a_start_becomes_the_jobs_ga_values)
{
    static const struct {
        const char *start;
        int rc;
        double want[4];
    } cases[] = {
        {"{\"Mesh.MeshSizeMax\":{\"relative\":1.2},\"Mesh.Smoothing\":4,\"Mesh.Algorithm\":5,"
         "\"Mesh.RecombineAll\":1}", 0, {1.2, 4, 1, 1}},
        /* an absolute length: its fraction of S */
        {"{\"Mesh.MeshSizeMax\":0.1,\"Mesh.Smoothing\":4,\"Mesh.Algorithm\":1,"
         "\"Mesh.RecombineAll\":0}", 0, {1.0, 4, 0, 0}},
        /* clamped: 2 S above 1.5 S, smoothing 14 above 10; algorithm 2 not listed: default 6 */
        {"{\"Mesh.MeshSizeMax\":{\"relative\":2},\"Mesh.Smoothing\":14,\"Mesh.Algorithm\":2,"
         "\"Mesh.RecombineAll\":1}", 1, {1.5, 10, 2, 1}},
        /* unset at the defaults (a relative variable's: 1 S), a fixed parameter ignored */
        {"{\"Mesh.Smoothing\":3,\"Mesh.MeshSizeFactor\":0.5}", 1, {1.0, 3, 2, 0}},
    };
    struct jobspec js;
    struct rpc_error e;
    cr_assert_eq(validate("{" GEO ",\"metric\":{\"size\":0.1},\"variables\":["
                          "{\"name\":\"Mesh.MeshSizeMax\",\"relative\":true,\"min\":0.67,"
                          "\"max\":1.5},{\"name\":\"Mesh.Smoothing\",\"max\":10},"
                          "{\"name\":\"Mesh.Algorithm\",\"values\":[1,5,6]},"
                          "{\"name\":\"Mesh.RecombineAll\"}]}",
                          &js, &e),
                 0, "%s", e.message);
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        double x[4] = {-1, -1, -1, -1};
        json_t *start = json_loads(cases[i].start, 0, NULL);
        cr_assert_not_null(start, "case %zu", i);
        cr_expect_eq(jobspec_start_values(js.spec, start, x), cases[i].rc, "case %zu", i);
        for (size_t k = 0; k < 4; k++)
            cr_expect_float_eq(x[k], cases[i].want[k], 1e-12, "case %zu value %zu: %g", i, k,
                               x[k]);
        json_decref(start);
    }
    cr_expect_eq(jobspec_start_values(js.spec, json_null(), (double[4]){0}), -1);
    jobspec_free(&js);
}
