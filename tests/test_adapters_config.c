/* test_adapters_config.c: daemon/adapters_config.c — built-ins, the file format, errors. */
#include <criterion/criterion.h>
#include <stdio.h>
#include <string.h>

#include "../daemon/adapters_config.h"

static int parse(const char *text, struct adapters_config *cfg, char *err, size_t errlen)
{
    json_error_t je;
    json_t *root = text ? json_loads(text, 0, &je) : NULL;
    int rc = adapters_config_parse(cfg, root, "/etc/meshtune", "/opt/mt/bin", "test.json", err,
                                   errlen);
    json_decref(root);
    return rc;
}

Test(adapters_config, builtins_without_a_file)
{
    struct adapters_config cfg;
    char err[512];
    cr_assert_eq(parse(NULL, &cfg, err, sizeof err), 0, "%s", err);
    const struct adapter_entry *g = adapters_config_find(&cfg, "gmsh");
    cr_assert(g);
    cr_expect_str_eq(g->executable, "/opt/mt/bin/meshtune-worker-gmsh");
    cr_expect(adapters_config_find(&cfg, "netgen") != NULL);
    char **argv = adapters_config_argv(g);
    cr_expect_str_eq(argv[0], "/opt/mt/bin/meshtune-worker-gmsh");
    cr_expect_str_eq(argv[1], "--timeout-ms");
    cr_expect_str_eq(argv[2], "30000");
    /* A memory limit by default: 2 GiB, or the instances' share of half the memory. */
    char mem[32];
    cr_expect(g->memory_limit > 0 && g->memory_limit <= ADAPTERS_CONFIG_DEFAULT_MEMORY_LIMIT);
    snprintf(mem, sizeof mem, "%llu", (unsigned long long)g->memory_limit);
    cr_expect_str_eq(argv[3], "--memory-limit");
    cr_expect_str_eq(argv[4], mem);
    cr_expect_str_eq(argv[5], "--load-timeout-ms");
    cr_expect_str_eq(argv[6], "5000");
    cr_expect_str_eq(argv[7], "--user");
    cr_expect_str_eq(argv[8], "nobody");
    cr_expect_null(argv[9]);
    adapters_config_argv_free(argv);
    adapters_config_free(&cfg);
}

Test(adapters_config, the_daemons_worker_priority_reaches_the_worker)
{
    struct adapters_config cfg;
    char err[512];
    cr_assert_eq(parse(NULL, &cfg, err, sizeof err), 0, "%s", err);
    struct adapter_entry *g = (struct adapter_entry *)adapters_config_find(&cfg, "gmsh");
    g->batch = 1; /* the daemon's default */
    char **argv = adapters_config_argv(g);
    cr_expect_str_eq(argv[9], "--batch");
    cr_expect_null(argv[10]);
    adapters_config_argv_free(argv);
    g->nice = 10; /* --worker-nice 10 */
    argv = adapters_config_argv(g);
    cr_expect_str_eq(argv[9], "--batch");
    cr_expect_str_eq(argv[10], "--nice");
    cr_expect_str_eq(argv[11], "10");
    cr_expect_null(argv[12]);
    adapters_config_argv_free(argv);
    g->batch = 2; /* --worker-policy idle */
    g->nice = 0;
    argv = adapters_config_argv(g);
    cr_expect_str_eq(argv[9], "--idle");
    cr_expect_null(argv[10]);
    adapters_config_argv_free(argv);
    g->batch = g->nice = 0; /* --worker-policy normal: nothing asked of the worker */
    argv = adapters_config_argv(g);
    cr_expect_null(argv[9]);
    adapters_config_argv_free(argv);
    adapters_config_free(&cfg);
}

Test(adapters_config, entries_and_argv)
{
    struct adapters_config cfg;
    char err[512];
    cr_assert_eq(parse("{\"adapters\": [{\"name\": \"gmsh\", \"executable\": \"/usr/bin/w\", "
                       "\"instances\": 2, \"memory_limit\": 1000000, "
                       "\"load_timeout_ms\": 2500, \"user\": \"meshtune-sandbox\", "
                       "\"space\": {\"Mesh.Algorithm\": {\"values\": [5, 6]}}},"
                       "{\"name\": \"ansys\", \"executable\": \"bin/meshtune-worker-exec\", "
                       "\"args\": [\"--config\", \"ansys.json\"], \"launcher\": [\"ssh\", \"n3\"],"
                       " \"timeout_ms\": 600000}]}", &cfg, err, sizeof err), 0, "%s", err);
    const struct adapter_entry *g = adapters_config_find(&cfg, "gmsh");
    cr_expect_eq(g->instances, 2);
    cr_expect_eq(g->builtin, 0);
    char **argv = adapters_config_argv(g);
    const char *want[] = {"/usr/bin/w", "--timeout-ms", "30000", "--memory-limit", "1000000",
                          "--load-timeout-ms", "2500", "--user", "meshtune-sandbox", "--space", "{\"Mesh.Algorithm\":{\"values\":[5,6]}}", NULL};
    for (int i = 0; want[i]; i++)
        cr_expect_str_eq(argv[i], want[i]);
    adapters_config_argv_free(argv);
    const struct adapter_entry *a = adapters_config_find(&cfg, "ansys");
    cr_expect_str_eq(a->executable, "/etc/meshtune/bin/meshtune-worker-exec");
    argv = adapters_config_argv(a);
    cr_expect_str_eq(argv[0], "ssh");
    cr_expect_str_eq(argv[1], "n3");
    cr_expect_str_eq(argv[3], "--config");
    cr_expect_str_eq(argv[6], "600000");
    cr_expect_str_eq(argv[7], "--memory-limit"); /* the default, no "memory_limit" given */
    adapters_config_argv_free(argv);
    cr_expect_eq(cfg.n, 3);
    adapters_config_free(&cfg);
}

/* "memory_limit": 0 says no limit at all; the default is one. */
Test(adapters_config, memory_limit_zero_is_none)
{
    struct adapters_config cfg;
    char err[512];
    cr_assert_eq(parse("{\"adapters\": [{\"name\": \"gmsh\", \"executable\": \"/usr/bin/w\", "
                       "\"memory_limit\": 0}]}", &cfg, err, sizeof err), 0, "%s", err);
    const struct adapter_entry *g = adapters_config_find(&cfg, "gmsh");
    cr_assert(g);
    cr_expect_eq(g->memory_limit, 0);
    char **argv = adapters_config_argv(g);
    for (int i = 0; argv[i]; i++)
        cr_expect_str_neq(argv[i], "--memory-limit");
    adapters_config_argv_free(argv);
    adapters_config_free(&cfg);
}

struct bad_config {
    const char *text;
    const char *message;
};

/* A file that is not a registry at all fails as a whole. */
Test(adapters_config, a_file_that_is_no_registry_fails_whole)
{
    struct adapters_config cfg;
    char err[512] = "";
    cr_expect_neq(parse("[]", &cfg, err, sizeof err), 0);
    cr_expect(strstr(err, "test.json: expected {\"adapters\"") != NULL, "%s", err);
    cr_expect_eq(cfg.n, 0);
}

/* A bad entry is kept as its name and its error (the file and the field), beside a good one
 * that still serves; the built-ins stay. */
static const struct bad_config bad_configs[] = {
    {"{\"adapters\": [{\"executable\": \"x\"}]}", "needs a non-empty \"name\""},
    {"{\"adapters\": [{\"name\": \"a\"}]}", "adapter \"a\": \"executable\""},
    {"{\"adapters\": [{\"name\": \"a\", \"executable\": \"x\", \"instances\": 0}]}",
     "\"instances\" must be an integer 1..64"},
    {"{\"adapters\": [{\"name\": \"a\", \"executable\": \"x\", \"colour\": 1}]}",
     "unknown field \"colour\""},
    {"{\"adapters\": [{\"name\": \"a\", \"executable\": \"x\"}, {\"name\": \"a\", "
     "\"executable\": \"y\"}]}", "defined twice"},
    {"{\"adapters\": [{\"name\": \"a\", \"executable\": \"x\", \"args\": [1]}]}",
     "\"args\"[0] must be a string"},
    {"{\"adapters\": [{\"name\": \"a\", \"executable\": \"x\", \"load_timeout_ms\": 0}]}",
     "\"load_timeout_ms\" must be an integer 1..86400000"},
    {"{\"adapters\": [{\"name\": \"a\", \"executable\": \"x\", \"user\": \"root\"}]}",
     "\"user\" must name an unprivileged user"},
    {"{\"adapters\": [{\"name\": \"a\", \"executable\": \"x\", \"user\": \"a b\"}]}",
     "\"user\" must name an unprivileged user"},
    {"{\"adapters\": [{\"name\": \"a\", \"executable\": \"x\", \"user\": 7}]}",
     "\"user\" must name an unprivileged user"},
};

Test(adapters_config, errors_name_the_entry_and_field)
{
    for (size_t i = 0; i < sizeof bad_configs / sizeof bad_configs[0]; i++) {
        struct adapters_config cfg;
        char err[512] = "";
        /* The bad entry comes after a good one named "good". */
        char text[1024];
        snprintf(text, sizeof text, "{\"adapters\": [{\"name\": \"good\", \"executable\": "
                 "\"/bin/w\"}, %s", strchr(bad_configs[i].text, '[') + 1);
        cr_assert_eq(parse(text, &cfg, err, sizeof err), 0, "%s: %s", text, err);
        const struct adapter_entry *good = adapters_config_find(&cfg, "good");
        cr_expect(good && !good->error, "%s", text);
        cr_expect(adapters_config_find(&cfg, "gmsh") != NULL);
        const struct adapter_entry *bad = &cfg.entries[cfg.n - 1];
        cr_expect(bad->error && strstr(bad->error, bad_configs[i].message) &&
                  !strncmp(bad->error, "test.json: ", 11), "%s: %s", text,
                  bad->error ? bad->error : "(no error)");
        cr_expect(adapters_config_find(&cfg, bad->name) != bad, "%s", text);
        adapters_config_free(&cfg);
    }
}

Test(adapters_config, entries_compare_by_what_they_start)
{
    struct adapters_config a, b;
    char err[512];
    const char *one = "{\"adapters\": [{\"name\": \"x\", \"executable\": \"/bin/w\", "
                      "\"space\": {\"p\": {\"min\": 1}}}]}";
    cr_assert_eq(parse(one, &a, err, sizeof err), 0, "%s", err);
    cr_assert_eq(parse(one, &b, err, sizeof err), 0, "%s", err);
    cr_expect(adapters_config_entry_same(adapters_config_find(&a, "x"),
                                         adapters_config_find(&b, "x")));
    adapters_config_free(&b);
    cr_assert_eq(parse("{\"adapters\": [{\"name\": \"x\", \"executable\": \"/bin/w\"}]}", &b,
                       err, sizeof err), 0, "%s", err);
    cr_expect(!adapters_config_entry_same(adapters_config_find(&a, "x"),
                                          adapters_config_find(&b, "x")));
    adapters_config_free(&a);
    adapters_config_free(&b);
}
