/* test_client.c: client/common.c, job_args.c and metric_args.c as units — every submit and history
 * option into protocol JSON and every refusal with its message, the recommended variables
 * less the --set ones, history as CSV, the live progress line, and geometry files sent as
 * text or base64. Talking to the daemon is the integration tests' part
 * (tests/integration/cli_test.py). */
#include <criterion/criterion.h>
#include <stdio.h>
#include <string.h>
#include <fcntl.h>
#include <unistd.h>

/* The client is a program, not a library: its shared module is compiled in here. */
#include "../client/common.c"
#include "../client/job_args.c"
#include "../client/metric_args.c"
#include "../client/rpc_client.c"
#include "../client/sweep_args.c"

static const struct {
    const char *arg;
    const char *json; /* NULL: refused */
} var_cases[] = {
    {"Mesh.Algorithm", "{\"name\":\"Mesh.Algorithm\"}"},
    {"Mesh.MeshSizeFactor=0.5:2", "{\"name\":\"Mesh.MeshSizeFactor\",\"min\":0.5,\"max\":2}"},
    {"Mesh.Smoothing=0:10:4", "{\"name\":\"Mesh.Smoothing\",\"min\":0,\"max\":10,\"bits\":4}"},
    {"Mesh.Algorithm=1,6,8", "{\"name\":\"Mesh.Algorithm\",\"values\":[1,6,8]}"},
    {"=1:2", NULL},
    {"A=1", "{\"name\":\"A\",\"values\":[1]}"}, /* the daemon says why one value is not enough */
    {"A=1:x", NULL},
    {"A=1:2:3:4", NULL},
    {"A=1:2:0", NULL},
    {"A=1:2:31", NULL},
    {"A=1:2:2.5", NULL},
    /* a length as fractions of the size S: the protocol's relative variable */
    {"Mesh.MeshSizeMax=0.67S:1.5S",
     "{\"name\":\"Mesh.MeshSizeMax\",\"relative\":true,\"min\":0.67,\"max\":1.5}"},
    {"Mesh.MeshSizeMax=0.5S:2S:6",
     "{\"name\":\"Mesh.MeshSizeMax\",\"relative\":true,\"min\":0.5,\"max\":2,\"bits\":6}"},
    {"Mesh.MeshSizeMax=0.67S:1.5", NULL}, /* mixed ends */
    {"Mesh.MeshSizeMax=0.1:1.5S", NULL},
    {"Mesh.MeshSizeMax=0S:1S", NULL},
    {"Mesh.MeshSizeMax=-1S:1S", NULL},
    {"Mesh.MeshSizeMax=0.5S:1S:4S", NULL},
    {"Mesh.MeshSizeMax=S:1S", NULL},
    {"Mesh.Algorithm=1S,6S", NULL},
    {"A=", NULL},
};

Test(client, parse_var_table)
{
    for (size_t i = 0; i < sizeof var_cases / sizeof var_cases[0]; i++) {
        json_t *v = NULL;
        int rc = client_parse_var("submit", var_cases[i].arg, &v);
        if (!var_cases[i].json) {
            cr_expect_eq(rc, -1, "case %zu '%s' accepted", i, var_cases[i].arg);
            continue;
        }
        cr_assert_eq(rc, 0, "case %zu '%s'", i, var_cases[i].arg);
        char *s = json_dumps(v, JSON_COMPACT | JSON_REAL_PRECISION(15));
        cr_expect_str_eq(s, var_cases[i].json, "case %zu", i);
        free(s);
        json_decref(v);
    }
}

Test(client, parse_set)
{
    json_t *fixed = json_object();
    cr_expect_eq(client_parse_set("submit", "Mesh.Smoothing=5", fixed), 0);
    cr_expect_eq(client_parse_set("submit", "Mesh.RecombineAll=true", fixed), 0);
    cr_expect_eq(client_parse_set("submit", "grading=0.25", fixed), 0);
    cr_expect_eq(client_parse_set("submit", "x=", fixed), -1);
    cr_expect_eq(client_parse_set("submit", "=3", fixed), -1);
    cr_expect_eq(client_parse_set("submit", "x=abc", fixed), -1);
    cr_expect_eq(client_parse_set("submit", "Mesh.MeshSizeMax=1.2S", fixed), 0);
    cr_expect_eq(client_parse_set("submit", "x=0S", fixed), -1);
    cr_expect_eq(client_parse_set("submit", "x=S", fixed), -1);
    char *s = json_dumps(fixed, JSON_COMPACT);
    cr_expect_str_eq(s, "{\"Mesh.Smoothing\":5,\"Mesh.RecombineAll\":true,\"grading\":0.25,"
                        "\"Mesh.MeshSizeMax\":{\"relative\":1.2}}");
    free(s);
    json_decref(fixed);
}

Test(client, progress_line)
{
    char line[256];
    json_t *p = json_pack("{s:i, s:i, s:i, s:i, s:i, s:i, s:i, s:i, s:f, s:f}", "generation", 3,
                          "max_generations", 20, "evaluations", 25, "meshes", 21, "cached", 4,
                          "max_iterations", 50, "clones", 4, "failures", 1, "best_score", 4.12,
                          "elapsed_s", 10.0);
    client_format_progress(line, sizeof line, p);
    cr_expect_str_eq(line, "gen 3/20  evals 25/50  meshed 21  cached 4  failures 1  best 4.12  "
                           "elapsed 10.0s  ETA 10.0s");
    json_object_set_new(p, "best_score", json_null());
    json_object_set_new(p, "evaluations", json_integer(0));
    json_object_set_new(p, "elapsed_s", json_real(4000));
    client_format_progress(line, sizeof line, p);
    cr_expect_str_eq(line, "gen 3/20  evals 0/50  meshed 21  cached 4  failures 1  best -  "
                           "elapsed 1h06m  ETA -");
    /* An older daemon without "evaluations": the budget is read from "meshes". */
    json_object_del(p, "evaluations");
    client_format_progress(line, sizeof line, p);
    cr_expect_str_eq(line, "gen 3/20  evals 21/50  meshed 21  cached 4  failures 1  best -  "
                           "elapsed 1h06m  ETA 1h32m");
    /* A generation limit that cannot end the job before its budget is not printed. */
    json_object_set_new(p, "max_generations", json_integer(10000));
    json_object_set_new(p, "max_iterations", json_integer(90));
    json_object_set_new(p, "elapsed_s", json_real(10.5));
    client_format_progress(line, sizeof line, p);
    cr_expect_str_eq(line, "gen 3  evals 21/90  meshed 21  cached 4  failures 1  best -  "
                           "elapsed 10.5s  ETA 34.5s");
    /* Without an evaluation budget the generation limit is the job's only bound. */
    json_object_set_new(p, "max_iterations", json_integer(0));
    client_format_progress(line, sizeof line, p);
    cr_expect_str_eq(line, "gen 3/10000  evals 21  meshed 21  cached 4  failures 1  best -  "
                           "elapsed 10.5s  ETA -");
    json_decref(p);
}

static json_t *geometry_of(const char *name, const void *bytes, size_t n)
{
    char path[64];
    snprintf(path, sizeof path, "/tmp/test_client_%d.%s", (int)getpid(), name);
    FILE *f = fopen(path, "wb");
    cr_assert_not_null(f);
    fwrite(bytes, 1, n, f);
    fclose(f);
    json_t *g = client_geometry_from_file("submit", path, NULL);
    unlink(path);
    return g;
}

Test(client, geometry_text_or_base64)
{
    json_t *g = geometry_of("geo", "Point(1) = {0, 0, 0};\n", 22);
    cr_assert_not_null(g);
    cr_expect_str_eq(json_string_value(json_object_get(g, "format")), "geo");
    cr_expect_str_eq(json_string_value(json_object_get(g, "content")), "Point(1) = {0, 0, 0};\n");
    json_decref(g);
    g = geometry_of("msh", "\x00\x01\x02\xff", 4); /* binary MSH */
    cr_assert_not_null(g);
    cr_expect_null(json_object_get(g, "content"));
    cr_expect_str_eq(json_string_value(json_object_get(g, "content_base64")), "AAEC/w==");
    json_decref(g);
    g = geometry_of("STEP", "caf\xc3\xa9", 5); /* UTF-8 text; extension case-insensitive */
    cr_assert_not_null(g);
    cr_expect_str_eq(json_string_value(json_object_get(g, "format")), "step");
    cr_expect_not_null(json_object_get(g, "content"));
    json_decref(g);
    /* Bytes the old check took for text and jansson refuses (an overlong '/', a surrogate):
     * base64, or the geometry would be lost on the way. */
    g = geometry_of("geo", "a\xc0\xaf", 3);
    cr_assert_not_null(g);
    cr_expect_null(json_object_get(g, "content"));
    cr_expect_not_null(json_object_get(g, "content_base64"));
    json_decref(g);
    g = geometry_of("geo", "\xed\xa0\x80", 3);
    cr_assert_not_null(g);
    cr_expect_not_null(json_object_get(g, "content_base64"));
    json_decref(g);
    /* Any extension is the format the daemon judges; none is a question for --format. */
    g = geometry_of("Dxf", "x", 1);
    cr_assert_not_null(g);
    cr_expect_str_eq(json_string_value(json_object_get(g, "format")), "dxf");
    json_decref(g);
    cr_expect_null(client_geometry_from_file("submit", "/tmp/no-extension", NULL));
    cr_expect_null(client_geometry_from_file("submit", "/tmp/a.b/noext", NULL));
    cr_expect_null(client_geometry_from_file("submit", "/nonexistent/x.geo", NULL));
}

Test(client, unreachable_daemon_is_exit_3)
{
    struct client_opts o = {"127.0.0.1:1", NULL, 0};
    struct rpc_client c;
    cr_expect_eq(client_connect("server", &o, &c), EXIT_UNREACHABLE);
    o.connect = "unix:/nonexistent/meshtuned.sock";
    cr_expect_eq(client_connect("server", &o, &c), EXIT_UNREACHABLE);
    o.connect = "no-port";
    cr_expect_eq(client_connect("server", &o, &c), EXIT_UNREACHABLE);
    o.connect = "127.0.0.1:1";
    o.token_file = "/nonexistent/token";
    cr_expect_eq(client_connect("server", &o, &c), EXIT_FILE);
}

/* ---- submit and history command lines ---- */

/* json_equal, but 5 and 5.0 are the same number (the daemon reads both alike). */
static int same_json(const json_t *a, const json_t *b)
{
    const char *key;
    const json_t *v;
    size_t i;
    if (json_is_number(a) && json_is_number(b))
        return json_number_value(a) == json_number_value(b);
    if (json_is_object(a) && json_is_object(b)) {
        if (json_object_size(a) != json_object_size(b))
            return 0;
        json_object_foreach((json_t *)a, key, v)
            if (!same_json(v, json_object_get(b, key)))
                return 0;
        return 1;
    }
    if (json_is_array(a) && json_is_array(b)) {
        if (json_array_size(a) != json_array_size(b))
            return 0;
        json_array_foreach(a, i, v)
            if (!same_json(v, json_array_get(b, i)))
                return 0;
        return 1;
    }
    return json_equal(a, b);
}

/* Runs fn with stderr into a file; returns what it wrote (static buffer). */
static char captured[4096];
static int with_stderr(int (*fn)(int, char **, void *), int argc, char **argv, void *out)
{
    char path[64];
    int saved = dup(2), fd, rc;
    snprintf(path, sizeof path, "/tmp/test_client_err_%d", (int)getpid());
    fflush(stderr);
    fd = open(path, O_WRONLY | O_CREAT | O_TRUNC, 0600);
    dup2(fd, 2);
    close(fd);
    rc = fn(argc, argv, out);
    fflush(stderr);
    dup2(saved, 2);
    close(saved);
    FILE *f = fopen(path, "r");
    size_t n = f ? fread(captured, 1, sizeof captured - 1, f) : 0;
    captured[n] = '\0';
    if (f)
        fclose(f);
    unlink(path);
    return rc;
}

static int run_submit(int argc, char **argv, void *out)
{
    return client_submit_args(argc, argv, out);
}

static int run_history(int argc, char **argv, void *out)
{
    return client_history_args(argc, argv, out);
}

/* Splits a command line at spaces into argv (static storage, no quoting). */
static int split(const char *line, char **argv, char *store, size_t cap)
{
    int n = 0;
    snprintf(store, cap, "%s", line);
    for (char *save = NULL, *t = strtok_r(store, " ", &save); t; t = strtok_r(NULL, " ", &save))
        argv[n++] = t;
    argv[n] = NULL;
    return n;
}

static const struct {
    const char *line;
    const char *params; /* the job.submit params without geometry; NULL: refused */
    int rc;             /* for refusals */
    const char *message; /* a part of the message a refusal prints */
} submit_cases[] = {
    {"submit g.geo", "{}", 0, NULL},
    {"submit g.geo --sweep extrude:0,0,0.5:5",
     "{\"sweep\": {\"extrude\": [0, 0, 0.5], \"layers\": 5}}", 0, NULL},
    {"submit g.geo --size 0.1 --sweep revolve:0,1,0:-1,0,0:90:1.5S",
     "{\"metric\": {\"size\": 0.1}, \"sweep\": {\"revolve\": {\"axis\": [0, 1, 0], "
     "\"point\": [-1, 0, 0], \"angle\": 90}, \"layer_size\": {\"relative\": 1.5}}}", 0, NULL},
    {"submit g.geo --sweep revolve:0,0,1:0,0,0:360", "{\"sweep\": {\"revolve\": {\"axis\": "
     "[0, 0, 1], \"point\": [0, 0, 0], \"angle\": 360}}}", 0, NULL},
    {"submit g.geo --sweep extrude:0,0,1:4:volume", "{\"sweep\": {\"extrude\": [0, 0, 1], "
     "\"layers\": 4, \"score\": \"volume\"}}", 0, NULL},
    {"submit g.geo --sweep revolve:0,0,1:0,0,0:45:seed", "{\"sweep\": {\"revolve\": {\"axis\": "
     "[0, 0, 1], \"point\": [0, 0, 0], \"angle\": 45}, \"score\": \"seed\"}}", 0, NULL},
    {"submit g.geo --sweep extrude:0,0", NULL, EXIT_USAGE, "the vector: expected X,Y,Z"},
    {"submit g.geo --sweep twist:1", NULL, EXIT_USAGE, "expected extrude:DX,DY,DZ[:LAYERS]"},
    {"submit g.geo --sweep extrude:0,0,1:2:3", NULL, EXIT_USAGE, "expected extrude"},
    {"submit g.geo --sweep extrude:0,0,1:x", NULL, EXIT_USAGE, "--sweep"},
    {"submit g.geo --sweep extrude:0,0,1:1S", NULL, EXIT_USAGE, "--sweep: a length relative"},
    {"submit g.geo --max-iterations 12",
     "{\"ga\": {\"overrides\": {\"max_iterations\": 12}}}", 0, NULL},
    {"submit g.geo --preset fast --ga population=6 --ga initial_population=8 --ga crossover=0.7 "
     "--ga mutation=0.05 --ga converge_n=3 --ga converge_tol=1e-4 --ga max_generations=9 "
     "--ga selection=tournament --ga tournament_size=3 --ga stratified=true "
     "--ga clone_retries=2 --ga guided=0 --ga max_iterations=40",
     "{\"ga\": {\"preset\": \"fast\", \"overrides\": {\"population\": 6, "
     "\"initial_population\": 8, "
     "\"crossover\": 0.7, \"mutation\": 0.05, \"converge_n\": 3, \"converge_tol\": 1e-4, "
     "\"max_generations\": 9, \"selection\": \"tournament\", \"tournament_size\": 3, "
     "\"stratified\": true, \"clone_retries\": 2, \"guided\": 0, \"max_iterations\": 40}}}",
     0, NULL},
    {"submit g.geo --ga max_iterations=0 --ga population=10000 --ga converge_tol=0 "
     "--ga crossover=1 --ga tournament_size=1000 --ga clone_retries=100",
     "{\"ga\": {\"overrides\": {\"max_iterations\": 0, \"population\": 10000, "
     "\"converge_tol\": 0, \"crossover\": 1, \"tournament_size\": 1000, "
     "\"clone_retries\": 100}}}", 0, NULL}, /* the ends of the ranges */
    {"submit g.geo --max-iterations 5 --ga max_iterations=7", /* the last one given */
     "{\"ga\": {\"overrides\": {\"max_iterations\": 7}}}", 0, NULL},
    {"submit g.geo --ga=stratified=false --ga selection=roulette",
     "{\"ga\": {\"overrides\": {\"stratified\": false, \"selection\": \"roulette\"}}}", 0, NULL},
    {"submit g.geo --ga surrogate=gp",
     "{\"ga\": {\"overrides\": {\"surrogate\": \"gp\"}}}", 0, NULL},
    {"submit g.geo --size 0.1 --var Mesh.MeshSizeMax=0.67S:1.5S --var Mesh.Algorithm=1,6",
     "{\"metric\": {\"size\": 0.1}, \"variables\": [{\"name\": \"Mesh.MeshSizeMax\", "
     "\"relative\": true, \"min\": 0.67, \"max\": 1.5}, {\"name\": \"Mesh.Algorithm\", "
     "\"values\": [1, 6]}]}", 0, NULL},
    {"submit g.geo --size 0.1 --set Mesh.MeshSizeMax=1.2S --set Mesh.Smoothing=3",
     "{\"metric\": {\"size\": 0.1}, \"fixed\": {\"Mesh.MeshSizeMax\": {\"relative\": 1.2}, "
     "\"Mesh.Smoothing\": 3}}", 0, NULL},
    {"submit g.geo --size 0.1 --max-edge 0.2", "{\"metric\": {\"size\": 0.1, \"max_edge\": 0.2}}",
     0, NULL},
    {"submit g.geo --size 0.1 --max-edge none", "{\"metric\": {\"size\": 0.1, \"max_edge\": null}}",
     0, NULL},
    {"submit g.geo --size 0.1 --max-edge 2S",
     "{\"metric\": {\"size\": 0.1, \"max_edge\": {\"relative\": 2}}}", 0, NULL},
    {"submit g.geo --max-span-deg 10", "{\"metric\": {\"max_span_deg\": 10}}", 0, NULL},
    {"submit g.geo --weights paper", "{\"metric\": {\"weights\": \"paper\"}}", 0, NULL},
    {"submit g.geo --weights pattern=5,count=0",
     "{\"metric\": {\"weights\": {\"pattern\": 5, \"count\": 0}}}", 0, NULL},
    {"submit g.geo --typical aspect_ratio_mean=1.4,corner_angle_dev=8",
     "{\"metric\": {\"typical\": {\"aspect_ratio_mean\": 1.4, \"corner_angle_dev\": 8}}}", 0,
     NULL},
    {"submit g.geo --project p --adapter netgen --seed 7 --priority -3 --warm-start 4 "
     "--warm-start 5 --format geo --watch --json",
     "{\"project\": \"p\", \"adapter\": \"netgen\", \"seed\": 7, \"priority\": -3, "
     "\"warm_start\": [4, 5]}", 0, NULL},
    {"submit g.geo --no-starts", "{\"starts\": []}", 0, NULL},
    /* refusals: a usage error naming the option and the value */
    {"submit", NULL, EXIT_USAGE, "usage: meshtune submit"},
    {"submit g.geo h.geo", NULL, EXIT_USAGE, "'h.geo' is a second"},
    {"submit g.geo --bogus", NULL, EXIT_USAGE, "unknown option '--bogus'"},
    {"submit g.geo --max-iterations", NULL, EXIT_USAGE, "--max-iterations needs a value"},
    {"submit g.geo --max-iterations -1", NULL, EXIT_USAGE, "--max-iterations: expected an integer"},
    {"submit g.geo --max-iterations 1000001", NULL, EXIT_USAGE, "got '1000001'"},
    {"submit g.geo --ga population", NULL, EXIT_USAGE, "KEY=VALUE with KEY one of"},
    {"submit g.geo --ga colony=4", NULL, EXIT_USAGE, "--ga colony=4"},
    {"submit g.geo --ga population=0", NULL, EXIT_USAGE,
     "--ga population: expected an integer 1..10000"},
    {"submit g.geo --ga population=2.5", NULL, EXIT_USAGE, "--ga population"},
    {"submit g.geo --ga crossover=1.5", NULL, EXIT_USAGE, "--ga crossover: expected a number 0..1"},
    {"submit g.geo --ga converge_tol=-1", NULL, EXIT_USAGE, "--ga converge_tol"},
    {"submit g.geo --ga stratified=yes", NULL, EXIT_USAGE,
     "--ga stratified: expected true or false"},
    {"submit g.geo --ga selection=best", NULL, EXIT_USAGE, "roulette|tournament, got 'best'"},
    {"submit g.geo --ga surrogate=forest", NULL, EXIT_USAGE, "parzen|gp, got 'forest'"},
    {"submit g.geo --ga tournament_size=1001", NULL, EXIT_USAGE, "--ga tournament_size"},
    {"submit g.geo --ga clone_retries=101", NULL, EXIT_USAGE, "--ga clone_retries"},
    {"submit g.geo --ga guided=-1", NULL, EXIT_USAGE, "--ga guided"},
    {"submit g.geo --ga initial_population=0", NULL, EXIT_USAGE, "--ga initial_population"},
    {"submit g.geo --ga max_generations=0", NULL, EXIT_USAGE, "--ga max_generations"},
    {"submit g.geo --ga converge_n=10001", NULL, EXIT_USAGE, "--ga converge_n"},
    {"submit g.geo --ga mutation=x", NULL, EXIT_USAGE, "--ga mutation: expected a number"},
    {"submit g.geo --var Mesh.MeshSizeMax=0.67S:1.5S", NULL, EXIT_USAGE,
     "--var Mesh.MeshSizeMax: a length relative to the size S needs --size"},
    {"submit g.geo --set Mesh.MeshSizeMax=1.2S", NULL, EXIT_USAGE, "--set Mesh.MeshSizeMax"},
    {"submit g.geo --max-edge 1.5S", NULL, EXIT_USAGE, "--max-edge"},
    {"submit g.geo --size 0.1 --var Mesh.MeshSizeMax=0.67S:0.2", NULL, EXIT_USAGE,
     "one end is a fraction of the size S"},
    {"submit g.geo --var A --var A", NULL, EXIT_USAGE, "--var A given twice"},
    {"submit g.geo --var A=1:2 --set A=1", NULL, EXIT_USAGE, "--set A: A is also tuned"},
    {"submit g.geo --size 0", NULL, EXIT_USAGE, "--size: expected a positive number"},
    {"submit g.geo --size x", NULL, EXIT_USAGE, "--size: expected a number, got 'x'"},
    {"submit g.geo --max-edge -1", NULL, EXIT_USAGE, "--max-edge: expected a positive number"},
    {"submit g.geo --max-edge 0S", NULL, EXIT_USAGE, "--max-edge"},
    {"submit g.geo --max-span-deg 0.3", NULL, EXIT_USAGE, "--max-span-deg: metric.max_span_deg"},
    {"submit g.geo --weights heavy", NULL, EXIT_USAGE,
     "--weights: metric.weights: unknown weight set 'heavy'"},
    {"submit g.geo --weights pattern=2e6", NULL, EXIT_USAGE, "--weights: metric.weights.pattern"},
    {"submit g.geo --weights pattern", NULL, EXIT_USAGE, "unknown weight set 'pattern'"},
    {"submit g.geo --weights pattern=x", NULL, EXIT_USAGE, "--weights pattern: expected a number"},
    {"submit g.geo --weights colour=1", NULL, EXIT_USAGE, "metric.weights.colour"},
    {"submit g.geo --typical aspect_ratio_mean=1", NULL, EXIT_USAGE,
     "--typical: metric.typical.aspect_ratio_mean"},
    {"submit g.geo --typical speed=1", NULL, EXIT_USAGE, "--typical: metric.typical.speed"},
    {"submit g.geo --metric /nonexistent/m.json", NULL, EXIT_FILE, "--metric /nonexistent/m.json"},
    {"submit g.geo --seed -1", NULL, EXIT_USAGE, "--seed"},
    {"submit g.geo --priority 101", NULL, EXIT_USAGE, "--priority"},
    {"submit g.geo --warm-start 0", NULL, EXIT_USAGE, "--warm-start"},
};

Test(client, submit_options_to_params)
{
    for (size_t i = 0; i < sizeof submit_cases / sizeof submit_cases[0]; i++) {
        char store[1024], *argv[64];
        struct client_submit a;
        int argc = split(submit_cases[i].line, argv, store, sizeof store);
        int rc = with_stderr(run_submit, argc, argv, &a);
        if (!submit_cases[i].params) {
            cr_expect_eq(rc, submit_cases[i].rc, "'%s': exit %d", submit_cases[i].line, rc);
            cr_expect(strstr(captured, submit_cases[i].message) != NULL,
                      "'%s' says '%s', not '%s'", submit_cases[i].line, captured,
                      submit_cases[i].message);
            cr_expect_null(a.params);
            continue;
        }
        cr_assert_eq(rc, EXIT_OK, "'%s': %s", submit_cases[i].line, captured);
        json_t *want = json_loads(submit_cases[i].params, 0, NULL);
        cr_assert_not_null(want, "case %zu", i);
        char *got = json_dumps(a.params, JSON_COMPACT | JSON_SORT_KEYS);
        cr_expect(json_equal(want, a.params), "'%s' gave %s", submit_cases[i].line, got);
        cr_expect_str_eq(a.geometry, "g.geo");
        free(got);
        json_decref(want);
        client_submit_free(&a);
    }
}

Test(client, submit_common_options_and_watch)
{
    char store[256], *argv[16];
    struct client_submit a;
    int argc = split("submit g.step --format step --watch --json --connect 127.0.0.1:9 "
                     "--token-file t", argv, store, sizeof store);
    cr_assert_eq(client_submit_args(argc, argv, &a), EXIT_OK);
    cr_expect(a.watch && a.o.json);
    cr_expect_str_eq(a.format, "step");
    cr_expect_str_eq(a.o.connect, "127.0.0.1:9");
    cr_expect_str_eq(a.o.token_file, "t");
    client_submit_free(&a);
}

static const char *metric_file(const char *text)
{
    static char path[64];
    snprintf(path, sizeof path, "/tmp/test_client_metric_%d.json", (int)getpid());
    FILE *f = fopen(path, "w");
    cr_assert_not_null(f);
    fputs(text, f);
    fclose(f);
    return path;
}

/* --metric FILE: its settings as they are, regions too; options given besides override its
 * fields, a weights or typical group merged field by field (a named set expanded first). */
Test(client, submit_metric_file_under_the_options)
{
    static const struct {
        const char *file, *options, *metric;
    } cases[] = {
        {"{\"size\": 0.2, \"regions\": [{\"kind\": \"pattern\", \"region\": \"strip\"}]}", "",
         "{\"size\": 0.2, \"regions\": [{\"kind\": \"pattern\", \"region\": \"strip\"}]}"},
        {"{\"size\": 0.2, \"max_edge\": 0.5}", " --size 0.1",
         "{\"size\": 0.1, \"max_edge\": 0.5}"},
        {"{\"weights\": {\"pattern\": 4, \"count\": 2}}", " --weights count=7",
         "{\"weights\": {\"pattern\": 4, \"count\": 7}}"},
        {"{\"weights\": {\"pattern\": 4}}", " --weights paper", "{\"weights\": \"paper\"}"},
        {"{\"weights\": \"paper\"}", " --weights pattern=5",
         "{\"weights\": {\"pattern\": 5, \"quality\": 2, \"count\": 1, \"triangle\": 1, "
         "\"oversize\": 1, \"invalid\": 10, \"resolution\": 0}}"},
        {"{\"typical\": {\"aspect_ratio_mean\": 1.4}}", " --typical aspect_ratio_dev=0.3",
         "{\"typical\": {\"aspect_ratio_mean\": 1.4, \"aspect_ratio_dev\": 0.3}}"},
        {"{\"size\": 0.1}", " --var Mesh.MeshSizeMax=0.5S:1S", NULL}, /* relative: size in file */
        {"{\"max_edge\": {\"relative\": 2}}", " --size 0.1", /* the file's relative, our size */
         "{\"max_edge\": {\"relative\": 2}, \"size\": 0.1}"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char line[512], store[512], *argv[16];
        struct client_submit a;
        snprintf(line, sizeof line, "submit g.geo --metric %s%s", metric_file(cases[i].file),
                 cases[i].options);
        int argc = split(line, argv, store, sizeof store);
        int rc = with_stderr(run_submit, argc, argv, &a);
        cr_assert_eq(rc, EXIT_OK, "case %zu: %s", i, captured);
        if (cases[i].metric) {
            json_t *want = json_loads(cases[i].metric, 0, NULL);
            char *got = json_dumps(json_object_get(a.params, "metric"), JSON_COMPACT);
            cr_expect(same_json(want, json_object_get(a.params, "metric")), "case %zu: %s", i,
                      got);
            free(got);
            json_decref(want);
        }
        client_submit_free(&a);
    }
    /* A bad file is a bad local file, named with the reason. */
    static const struct {
        const char *file, *message;
    } bad[] = {
        {"{\"size\": ", "--metric /tmp/test_client_metric_"},
        {"[1]", "expected a JSON object of metric settings"},
        {"{\"colour\": 1}", "metric.colour: unknown field"},
        {"{\"regions\": [{\"kind\": \"thickness\", \"between\": [\"a\", \"b\"]}]}",
         "metric.regions[0].layers"},
    };
    {
        char line[256], store[256], *argv[8];
        struct client_submit a;
        snprintf(line, sizeof line, "submit g.geo --metric %s --weights pattern=-1",
                 metric_file("{\"size\": 0.1}"));
        int argc = split(line, argv, store, sizeof store);
        cr_expect_eq(with_stderr(run_submit, argc, argv, &a), EXIT_USAGE);
        cr_expect(strstr(captured, "--weights: metric.weights.pattern") != NULL, "%s", captured);
    }
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        char line[256], store[256], *argv[8];
        struct client_submit a;
        snprintf(line, sizeof line, "submit g.geo --metric %s", metric_file(bad[i].file));
        int argc = split(line, argv, store, sizeof store);
        cr_expect_eq(with_stderr(run_submit, argc, argv, &a), EXIT_FILE, "bad %zu", i);
        cr_expect(strstr(captured, bad[i].message) != NULL, "bad %zu says '%s'", i, captured);
    }
    unlink(metric_file(""));
}

/* adapters.list as the daemon answers it, shortened. */
static const char adapters_list[] =
    "{\"adapters\": [{\"name\": \"netgen\", \"recommended\": [{\"name\": \"grading\", \"type\": "
    "\"real\", \"min\": 0.1, \"max\": 1, \"bits\": 8, \"default\": 0.3}]},"
    "{\"name\": \"gmsh\", \"recommended\": ["
    "{\"name\": \"Mesh.MeshSizeMax\", \"type\": \"real\", \"min\": 0.67, \"max\": 1.5, \"bits\": 8,"
    " \"default\": 1e22, \"relative\": true},"
    "{\"name\": \"Mesh.MeshSizeFactor\", \"type\": \"real\", \"min\": 0.05, \"max\": 2, "
    "\"bits\": 8,"
    " \"default\": 1},"
    "{\"name\": \"Mesh.Algorithm\", \"type\": \"categorical\", \"values\": [1, 5, 6], \"bits\": 2,"
    " \"default\": 6},"
    "{\"name\": \"Mesh.RecombineAll\", \"type\": \"bool\", \"bits\": 1, \"default\": 0}]}]}";

/* The params submit sends after adapters.list: NULL when it asks nothing (no --set, or --var
 * given), else what client_submit_recommended made of them; *rc its exit status. */
static json_t *with_recommended(const char *line, int *rc)
{
    char store[512], *argv[16];
    struct client_submit a;
    int argc = split(line, argv, store, sizeof store);
    json_t *ads = json_loads(adapters_list, 0, NULL), *params;
    cr_assert_not_null(ads);
    cr_assert_eq(client_submit_args(argc, argv, &a), EXIT_OK, "%s", line);
    params = json_incref(a.params);
    client_submit_free(&a);
    *rc = EXIT_OK;
    if (client_submit_needs_recommended(params))
        *rc = client_submit_recommended("submit", params, ads);
    json_decref(ads);
    return params;
}

static const char *names_of(const json_t *vars, char *buf, size_t len)
{
    size_t i, used = 0;
    const json_t *v;
    buf[0] = '\0';
    json_array_foreach(vars, i, v)
        used += (size_t)snprintf(buf + used, used < len ? len - used : 0, "%s%s", i ? " " : "",
                                 json_string_value(json_object_get(v, "name")));
    return buf;
}

/* --set on a recommended variable fixes it and tunes the rest, in the request's form. */
Test(client, set_on_a_recommended_variable_tunes_the_rest)
{
    char names[256];
    int rc;
    json_t *p = with_recommended("submit g.geo --size 0.1 --set Mesh.MeshSizeMax=1.2S", &rc);
    cr_assert_eq(rc, EXIT_OK);
    cr_expect_str_eq(names_of(json_object_get(p, "variables"), names, sizeof names),
                     "Mesh.MeshSizeFactor Mesh.Algorithm Mesh.RecombineAll");
    json_t *want = json_loads("[{\"name\": \"Mesh.MeshSizeFactor\", \"min\": 0.05, \"max\": 2, "
                              "\"bits\": 8}, {\"name\": \"Mesh.Algorithm\", \"values\": [1, 5, "
                              "6], \"bits\": 2}, {\"name\": \"Mesh.RecombineAll\", \"bits\": 1}]",
                              0, NULL);
    cr_expect(json_equal(want, json_object_get(p, "variables")));
    json_decref(want);
    json_decref(p);
    /* Without a size the relative one is left out, as the daemon leaves it out. */
    p = with_recommended("submit g.geo --set Mesh.Algorithm=5", &rc);
    cr_assert_eq(rc, EXIT_OK);
    cr_expect_str_eq(names_of(json_object_get(p, "variables"), names, sizeof names),
                     "Mesh.MeshSizeFactor Mesh.RecombineAll");
    json_decref(p);
    /* The job's adapter's list. */
    p = with_recommended("submit g.in2d --adapter netgen --set grading=0.5", &rc);
    cr_expect_eq(rc, EXIT_USAGE, "every recommended variable fixed");
    json_decref(p);
    /* A --set of no recommended variable, or with --var: the request stays as it is. */
    p = with_recommended("submit g.geo --set Mesh.Smoothing=3", &rc);
    cr_expect_eq(rc, EXIT_OK);
    cr_expect_null(json_object_get(p, "variables"));
    json_decref(p);
    p = with_recommended("submit g.geo --var Mesh.Smoothing --set Mesh.Algorithm=5", &rc);
    cr_expect_eq(rc, EXIT_OK);
    cr_expect_str_eq(names_of(json_object_get(p, "variables"), names, sizeof names),
                     "Mesh.Smoothing");
    json_decref(p);
    /* An adapter the daemon does not list: the daemon says so. */
    p = with_recommended("submit g.geo --adapter ansys --set Mesh.Algorithm=5", &rc);
    cr_expect_eq(rc, EXIT_OK);
    cr_expect_null(json_object_get(p, "variables"));
    json_decref(p);
}

Test(client, history_options_to_params)
{
    static const struct {
        const char *line, *params;
        int rc;
        const char *message;
    } cases[] = {
        {"history g.geo", "{\"order\": \"score\"}", 0, NULL},
        {"history g.geo --limit 5 --adapter netgen --size 0.1 --weights paper --csv",
         "{\"order\": \"score\", \"limit\": 5, \"adapter\": \"netgen\", \"metric\": {\"size\": "
         "0.1, \"weights\": \"paper\"}}", 0, NULL},
        {"history g.geo --order time --max-edge none --typical corner_angle_mean=20",
         "{\"order\": \"time\", \"metric\": {\"max_edge\": null, \"typical\": "
         "{\"corner_angle_mean\": 20}}}", 0, NULL},
        {"history", NULL, EXIT_USAGE, "usage: meshtune history"},
        {"history g.geo --limit 0", NULL, EXIT_USAGE, "--limit: expected an integer 1..10000"},
        {"history g.geo --limit 10001", NULL, EXIT_USAGE, "--limit"},
        {"history g.geo --order best", NULL, EXIT_USAGE, "--order: expected score or time"},
        {"history g.geo --csv --json", NULL, EXIT_USAGE, "--csv and --json"},
        {"history g.geo --weights pattern=-1", NULL, EXIT_USAGE, "--weights"},
        {"history g.geo --size -2", NULL, EXIT_USAGE, "--size"},
        {"history g.geo --metric /nonexistent.json", NULL, EXIT_FILE, "/nonexistent.json"},
        {"history g.geo --var A", NULL, EXIT_USAGE, "unknown option '--var'"},
        {"history g.geo h.geo", NULL, EXIT_USAGE, "one GEOMETRY only"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char store[512], *argv[32];
        struct client_history h;
        int argc = split(cases[i].line, argv, store, sizeof store);
        int rc = with_stderr(run_history, argc, argv, &h);
        if (!cases[i].params) {
            cr_expect_eq(rc, cases[i].rc, "'%s': exit %d", cases[i].line, rc);
            cr_expect(strstr(captured, cases[i].message) != NULL, "'%s' says '%s'",
                      cases[i].line, captured);
            continue;
        }
        cr_assert_eq(rc, EXIT_OK, "'%s': %s", cases[i].line, captured);
        json_t *want = json_loads(cases[i].params, 0, NULL);
        char *got = json_dumps(h.params, JSON_COMPACT);
        cr_expect(json_equal(want, h.params), "'%s' gave %s", cases[i].line, got);
        cr_expect_eq(h.csv, strstr(cases[i].line, "--csv") != NULL);
        free(got);
        json_decref(want);
        client_history_free(&h);
    }
}

Test(client, history_csv)
{
    json_t *r = json_loads(
        "{\"evaluations\": ["
        "{\"score\": 3.25, \"status\": \"ok\", \"params\": {\"a\": 1, \"b\": 0.1}},"
        "{\"score\": 4, \"status\": \"ok\", \"params\": {\"b\": 0.30000000000000004, \"a\": 2}},"
        "{\"score\": null, \"status\": \"failed\", \"params\": {\"a\": 3, \"c\": 1}}]}",
        0, NULL);
    char *out = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&out, &len);
    cr_assert_not_null(r);
    client_history_csv(f, r);
    fclose(f);
    cr_expect_str_eq(out, "score,status,a,b,c\n"
                          "3.25,ok,1,0.1,\n"
                          "4,ok,2,0.30000000000000004,\n"
                          ",failed,3,,1\n");
    free(out);
    json_decref(r);
}

/* The help names every ga.overrides field --ga takes. */
Test(client, submit_help_names_every_ga_field)
{
    char *out = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&out, &len);
    client_submit_usage(f);
    fclose(f);
    for (size_t k = 0; k < sizeof ga_fields / sizeof ga_fields[0]; k++)
        cr_expect(strstr(out, ga_fields[k].name) != NULL, "%s", ga_fields[k].name);
    free(out);
}
