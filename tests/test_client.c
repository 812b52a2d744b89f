/* test_client.c: client/common.c as units — --var and --set parsing into protocol JSON, the
 * live progress line, and geometry files sent as text or base64. Talking to the daemon is
 * the integration tests' part. */
#include <criterion/criterion.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

/* The client is a program, not a library: its shared module is compiled in here. */
#include "../client/common.c"
#include "../client/rpc_client.c"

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
        char *s = json_dumps(v, JSON_COMPACT);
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
    char *s = json_dumps(fixed, JSON_COMPACT);
    cr_expect_str_eq(s, "{\"Mesh.Smoothing\":5,\"Mesh.RecombineAll\":true,\"grading\":0.25}");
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
    cr_expect_null(geometry_of("dxf", "x", 1), "unknown extension");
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
