/* job_args.c: the command lines of `meshtune submit` and `meshtune history` as the params of
 * job.submit and history.query (proto/PROTOCOL.md): GA overrides, relative lengths, and the
 * recommended variables less the --set ones; the metric settings both take are
 * metric_args.c's. Pure: nothing here talks to the daemon, so tests/test_client.c checks every
 * mapping. */
#include "client.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

/* The options submit and history share: client_common_opt's, then the metric's. */
static int common_or_metric_opt(const char *cmd, int argc, char **argv, int *i,
                                struct client_opts *o, struct client_metric_args *m)
{
    int k = client_common_opt(cmd, argc, argv, i, o);
    return k ? k : client_metric_opt(cmd, argc, argv, i, m);
}

/* ---- GA overrides ---- */

/* ga.overrides as PROTOCOL.md's job.submit table gives them: judged here too, so that a bad
 * --ga value is a usage error naming the option (the daemon judges them again). */
static const struct {
    const char *name;
    char type; /* 'i' integer, 'n' number, 'b' bool, 's' one of `choices` */
    double min, max;
    const char *choices;
} ga_fields[] = {
    {"initial_population", 'i', 1, 10000, NULL},
    {"population", 'i', 1, 10000, NULL},
    {"max_generations", 'i', 1, 10000, NULL},
    {"crossover", 'n', 0, 1, NULL},
    {"mutation", 'n', 0, 1, NULL},
    {"converge_n", 'i', 0, 10000, NULL},
    {"converge_tol", 'n', 0, 1e300, NULL},
    {"max_iterations", 'i', 0, 1000000, NULL},
    {"selection", 's', 0, 0, "roulette|tournament"},
    {"tournament_size", 'i', 1, 1000, NULL},
    {"stratified", 'b', 0, 0, NULL},
    {"clone_retries", 'i', 0, 100, NULL},
    {"guided", 'i', 0, 10000, NULL},
    {"surrogate", 's', 0, 0, "parzen|gp"},
    {"acquisition", 's', 0, 0, "pool|climb"},
    {"endgame", 'n', 0, 0.9, NULL},
    {"trust_region", 'b', 0, 0, NULL},
    {"explore", 's', 0, 0, "uniform|basins"},
    {"sweep", 's', 0, 0, "climb|hold"},
    {"inert", 'b', 0, 0, NULL},
    {"global_box", 'n', 0, 1, NULL},
};

int client_parse_ga(const char *cmd, const char *opt, const char *arg, json_t *overrides)
{
    const char *eq = strchr(arg, '=');
    char name[64], label[128];
    size_t k, n = eq ? (size_t)(eq - arg) : 0;
    json_t *v = NULL;

    for (k = 0; eq && n < sizeof name && k < sizeof ga_fields / sizeof ga_fields[0]; k++)
        if (strlen(ga_fields[k].name) == n && !strncmp(ga_fields[k].name, arg, n))
            break;
    if (!eq || n >= sizeof name || k == sizeof ga_fields / sizeof ga_fields[0]) {
        fprintf(stderr, "meshtune %s: %s %s: expected KEY=VALUE with KEY one of", cmd, opt, arg);
        for (k = 0; k < sizeof ga_fields / sizeof ga_fields[0]; k++)
            fprintf(stderr, "%s %s", k ? "," : "", ga_fields[k].name);
        fprintf(stderr, "\n");
        return -1;
    }
    snprintf(name, sizeof name, "%s", ga_fields[k].name);
    /* "--ga population", or the option that stands for one field ("--max-iterations") */
    if (!strcmp(opt, "--ga"))
        snprintf(label, sizeof label, "%s %s", opt, name);
    else
        snprintf(label, sizeof label, "%s", opt);
    switch (ga_fields[k].type) {
    case 'i': {
        long long x;
        if (client_parse_int(cmd, label, eq + 1, (long long)ga_fields[k].min,
                             (long long)ga_fields[k].max, &x) < 0)
            return -1;
        v = json_integer(x);
        break;
    }
    case 'n': {
        double x;
        if (client_parse_number(cmd, label, eq + 1, &x) < 0)
            return -1;
        if (x < ga_fields[k].min || x > ga_fields[k].max) {
            fprintf(stderr, "meshtune %s: %s: expected a number %g..%g, got '%s'\n", cmd, label,
                    ga_fields[k].min, ga_fields[k].max, eq + 1);
            return -1;
        }
        v = client_number_json(x);
        break;
    }
    case 'b':
        if (!strcmp(eq + 1, "true") || !strcmp(eq + 1, "false")) {
            v = json_boolean(eq[1] == 't');
            break;
        }
        fprintf(stderr, "meshtune %s: %s: expected true or false, got '%s'\n", cmd, label, eq + 1);
        return -1;
    default: {
        const char *c = ga_fields[k].choices, *bar = NULL;
        size_t len = strlen(eq + 1);
        for (; c; c = bar ? bar + 1 : NULL) {
            size_t cl;
            bar = strchr(c, '|');
            cl = bar ? (size_t)(bar - c) : strlen(c);
            if (cl == len && !strncmp(c, eq + 1, len))
                break;
        }
        if (!c || !len) {
            fprintf(stderr, "meshtune %s: %s: expected %s, got '%s'\n", cmd, label,
                    ga_fields[k].choices, eq + 1);
            return -1;
        }
        v = json_string(eq + 1);
    }
    }
    json_object_set_new(overrides, name, v);
    return 0;
}

/* ---- submit ---- */

/* --areas each|LIST: "each", or a list of surface tags (integers) and physical surface names
 * (anything else), comma-separated. New reference, or NULL after a message. */
static json_t *client_parse_areas(const char *cmd, const char *v)
{
    json_t *list;
    if (!strcmp(v, "each"))
        return json_string("each");
    if (!(list = json_array()))
        return NULL;
    for (const char *p = v; *p;) {
        size_t n = strcspn(p, ",");
        char item[256], *end;
        long long tag;
        if (n == 0 || n >= sizeof item) {
            fprintf(stderr, "meshtune %s: --areas: expected each or a comma-separated list of "
                    "surface tags and physical surface names\n", cmd);
            json_decref(list);
            return NULL;
        }
        memcpy(item, p, n);
        item[n] = '\0';
        tag = strtoll(item, &end, 10);
        json_array_append_new(list, *end || tag <= 0 ? json_string(item) : json_integer(tag));
        p += n;
        if (*p == ',')
            p++;
    }
    return list;
}

void client_submit_usage(FILE *f)
{
    fprintf(f,
            "usage: meshtune submit GEOMETRY [--adapter A] [--format F] [--project P]\n"
            "          [--geometry-dir DIR]\n"
            "          [--preset fast|medium|slow|guided] [--max-iterations N]\n"
            "          [--ga KEY=VALUE]... [--var NAME[=MIN:MAX[:BITS]|=MINS:MAXS[:BITS]|=V1,...]]...\n"
            "          [--set NAME=VALUE|NAME=RS]... [--size S] [--max-edge L|RS|none]\n"
            "          [--max-span-deg D] [--weights default|paper|NAME=W,...]\n"
            "          [--typical NAME=V,...] [--metric SETTINGS.json] [--seed N]\n"
            "          [--priority N] [--warm-start JOB]... [--no-starts]\n"
            "          [--areas each|LIST] [--curve-nodes TAG=N]...\n"
            "          [--sweep extrude:DX,DY,DZ[:LAYERS][:volume]|\n"
            "                   revolve:AX,AY,AZ:PX,PY,PZ:ANGLE[:LAYERS][:volume]]\n"
            "          [--watch] [--connect ADDR] [--token-file FILE] [--json]\n"
            "  GEOMETRY      a geometry file, sent inline, in a format the adapter reads (its\n"
            "                extension; --format F when that does not say)\n"
            "  --geometry-dir DIR  a .geo and the files of DIR it names with Merge,\n"
            "                Include or ShapeFromFile (and they in turn), sent as one bundle\n"
            "  --adapter A   the mesher (default gmsh; `meshtune adapters` lists them)\n"
            "  --preset      GA settings: the paper's Table 1 (fast, medium, slow) or guided\n"
            "                (the default)\n"
            "  --max-iterations N  at most N evaluations (0: no limit); --ga max_iterations=N\n"
            "  --ga KEY=VALUE  one GA setting over the preset's (repeat): initial_population,\n"
            "                population, max_generations, converge_n, max_iterations,\n"
            "                tournament_size, clone_retries, guided (integers), crossover,\n"
            "                mutation, converge_tol (numbers), selection (roulette|tournament),\n"
            "                stratified (true|false), surrogate (parzen|gp: what ranks the\n"
            "                guided candidates), acquisition (pool|climb: how the GP picks),\n"
            "                endgame (0 .. 0.9: the share of the budget that refines the best\n"
            "                meshes), trust_region (true|false: local picks stay near the best),\n"
            "                explore (uniform|basins: where the early explore pick goes),\n"
            "                sweep (climb|hold: the incumbent's sweep at its sizes or climbed),\n"
            "                inert (true|false: skip candidates predicted to repeat a mesh),\n"
            "                global_box (0 .. 1: global picks stay near the best sizes)\n"
            "  --var         tune NAME (repeat); NAME alone: the adapter's whole range;\n"
            "                MINS:MAXS a length as fractions of the size S (0.67S:1.5S);\n"
            "                V1,V2,... a subset of a categorical's values. Without --var the\n"
            "                adapter's recommended variables are tuned\n"
            "  --set         fix NAME to VALUE (a number, true or false; RS: R times the size\n"
            "                S); without --var, a recommended variable given with --set is\n"
            "                fixed and the other recommended ones tuned\n"
            "  --size S      target element size (adds the element count term)\n"
            "  --max-edge    edge length limit L, R times S (RS), or none (default with --size:\n"
            "                1.5S; adds the oversize term)\n"
            "  --max-span-deg D  the angle a mesh edge on a curved curve may span (default 22.5)\n"
            "  --weights     a weight set (default, paper) or weights of the terms (pattern,\n"
            "                quality, count, triangle, oversize, invalid, resolution)\n"
            "  --typical     typical values of eq. (2): aspect_ratio_mean, aspect_ratio_dev,\n"
            "                corner_angle_mean, corner_angle_dev, parallel_deviation_mean,\n"
            "                parallel_deviation_dev\n"
            "  --metric F    metric settings as job.submit takes them (proto/PROTOCOL.md),\n"
            "                regions too; the options above override its fields\n"
            "  --seed N      the GA's random seed (default 0)\n"
            "  --priority N  -100..100, higher runs first (default 0)\n"
            "  --warm-start JOB  start from the best of earlier job JOB (repeat for several)\n"
            "  --no-starts   seed none of the adapter's start designs into generation 1\n"
            "                (a guided job tries them after the defaults and warm starts)\n"
            "  --areas       an area job: each surface (each) or those of LIST (surface tags and\n"
            "                physical surface names, comma-separated) optimized on its own, the\n"
            "                model delivered as one conforming mesh; needs --size\n"
            "  --curve-nodes TAG=N  an area job: curve TAG gets exactly N nodes (repeat)\n"
            "  --sweep       sweep the optimized section into hexahedra (wedges from\n"
            "                triangles) for the result: extrude along DX,DY,DZ, or revolve by\n"
            "                ANGLE degrees about the axis AX,AY,AZ through PX,PY,PZ; LAYERS N,\n"
            "                or RS for layers R times S long (default with --size: 1S); a last\n"
            "                field volume makes the GA score the swept volume, not the section\n"
            "  --watch       follow the job until it ends (exit 5 if it fails)\n"
            CLIENT_CONNECT_HELP);
}

void client_submit_free(struct client_submit *a)
{
    json_decref(a->params);
    a->params = NULL;
}

/* Does the job ask for a length relative to the size? Names the first option that does. */
static const char *relative_use(const json_t *params, char *buf, size_t len)
{
    const char *key;
    const json_t *v;
    size_t i;
    json_array_foreach(json_object_get(params, "variables"), i, v)
        if (json_is_true(json_object_get(v, "relative"))) {
            snprintf(buf, len, "--var %s", json_string_value(json_object_get(v, "name")));
            return buf;
        }
    json_object_foreach((json_t *)json_object_get(params, "fixed"), key, v)
        if (json_is_object(v)) {
            snprintf(buf, len, "--set %s", key);
            return buf;
        }
    v = json_object_get(json_object_get(params, "metric"), "max_edge");
    if (json_is_object(v)) {
        snprintf(buf, len, "--max-edge");
        return buf;
    }
    if (json_is_object(json_object_get(json_object_get(params, "sweep"), "layer_size"))) {
        snprintf(buf, len, "--sweep");
        return buf;
    }
    return NULL;
}

int client_submit_args(int argc, char **argv, struct client_submit *a)
{
    static const char cmd[] = "submit";
    struct client_metric_args m;
    json_t *vars = json_array(), *fixed = json_object(), *ga = json_object();
    json_t *overrides = json_object(), *warm = json_array(), *metric = NULL;
    json_t *areas = NULL, *curve_nodes = json_object();
    const char *v;
    char name[300];
    int rc = EXIT_USAGE;

    memset(a, 0, sizeof *a);
    a->params = json_object();
    client_metric_args_init(&m);
    for (int i = 1; i < argc; i++) {
        const char *arg = argv[i];
        long long n;
        int k = common_or_metric_opt(cmd, argc, argv, &i, &a->o, &m);
        if (k < 0)
            goto out;
        if (k)
            continue;
#define VALUE()                                                                                \
    if (!(v = client_opt_value(cmd, argc, argv, &i)))                                          \
        goto out;
        if (client_opt_is(arg, "--adapter")) {
            VALUE() json_object_set_new(a->params, "adapter", json_string(v));
        } else if (client_opt_is(arg, "--preset")) {
            VALUE() json_object_set_new(ga, "preset", json_string(v));
        } else if (client_opt_is(arg, "--project")) {
            VALUE() json_object_set_new(a->params, "project", json_string(v));
        } else if (client_opt_is(arg, "--format")) {
            VALUE() a->format = v;
        } else if (client_opt_is(arg, "--geometry-dir")) {
            VALUE() a->geometry_dir = v;
        } else if (client_opt_is(arg, "--var")) {
            json_t *var;
            VALUE() if (client_parse_var(cmd, v, &var) < 0) goto out;
            json_array_append_new(vars, var);
        } else if (client_opt_is(arg, "--set")) {
            VALUE() if (client_parse_set(cmd, v, fixed) < 0) goto out;
        } else if (client_opt_is(arg, "--ga")) {
            VALUE() if (client_parse_ga(cmd, "--ga", v, overrides) < 0) goto out;
        } else if (client_opt_is(arg, "--max-iterations")) {
            VALUE() snprintf(name, sizeof name, "max_iterations=%s", v);
            if (client_parse_ga(cmd, "--max-iterations", name, overrides) < 0)
                goto out;
        } else if (client_opt_is(arg, "--seed")) {
            VALUE() if (client_parse_int(cmd, "--seed", v, 0, (long long)1 << 53, &n) < 0)
                goto out;
            json_object_set_new(a->params, "seed", json_integer(n));
        } else if (client_opt_is(arg, "--warm-start")) {
            VALUE() if (client_parse_int(cmd, "--warm-start", v, 1, (long long)1 << 53, &n) < 0)
                goto out;
            json_array_append_new(warm, json_integer(n));
        } else if (client_opt_is(arg, "--priority")) {
            VALUE() if (client_parse_int(cmd, "--priority", v, -100, 100, &n) < 0) goto out;
            json_object_set_new(a->params, "priority", json_integer(n));
        } else if (client_opt_is(arg, "--areas")) {
            VALUE() json_decref(areas);
            if (!(areas = client_parse_areas(cmd, v)))
                goto out;
        } else if (client_opt_is(arg, "--curve-nodes")) {
            const char *eq;
            long long tag;
            VALUE() eq = strchr(v, '=');
            snprintf(name, sizeof name, "%.*s", eq ? (int)(eq - v) : 0, v);
            if (!eq || client_parse_int(cmd, "--curve-nodes TAG", name, 1, 1 << 30, &tag) < 0 ||
                client_parse_int(cmd, "--curve-nodes N", eq + 1, 2, 100000, &n) < 0) {
                if (!eq)
                    fprintf(stderr, "meshtune submit: --curve-nodes: expected TAG=N\n");
                goto out;
            }
            snprintf(name, sizeof name, "%lld", tag);
            json_object_set_new(curve_nodes, name, json_integer(n));
        } else if (client_opt_is(arg, "--sweep")) {
            json_t *sweep;
            VALUE() if (!(sweep = client_parse_sweep(cmd, v))) goto out;
            json_object_set_new(a->params, "sweep", sweep);
        } else if (!strcmp(arg, "--no-starts")) {
            json_object_set_new(a->params, "starts", json_array());
        } else if (!strcmp(arg, "--watch")) {
            a->watch = 1;
        } else if (arg[0] == '-' && arg[1]) {
            fprintf(stderr, "meshtune submit: unknown option '%s'\n", arg);
            client_submit_usage(stderr);
            goto out;
        } else if (!a->geometry) {
            a->geometry = arg;
        } else {
            fprintf(stderr, "meshtune submit: one GEOMETRY only ('%s' is a second)\n", arg);
            goto out;
        }
#undef VALUE
    }
    if (!a->geometry) {
        client_submit_usage(stderr);
        goto out;
    }
    {
        const char *key;
        json_t *x, *y;
        size_t i;
        json_array_foreach(vars, i, x) {
            const char *vn = json_string_value(json_object_get(x, "name"));
            for (size_t k = 0; k < i; k++)
                if (!strcmp(vn, json_string_value(json_object_get(json_array_get(vars, k),
                                                                  "name")))) {
                    fprintf(stderr, "meshtune submit: --var %s given twice\n", vn);
                    goto out;
                }
            json_object_foreach(fixed, key, y)
                if (!strcmp(key, vn)) {
                    fprintf(stderr, "meshtune submit: --set %s: %s is also tuned (--var %s); "
                            "a parameter is either tuned or fixed\n", key, key, key);
                    goto out;
                }
        }
    }
    if ((rc = client_metric_build(cmd, &m, &metric)) != EXIT_OK)
        goto out;
    rc = EXIT_USAGE;
    if (json_array_size(vars))
        json_object_set(a->params, "variables", vars);
    if (json_object_size(fixed))
        json_object_set(a->params, "fixed", fixed);
    if (metric)
        json_object_set(a->params, "metric", metric);
    if (json_object_size(overrides))
        json_object_set(ga, "overrides", overrides);
    if (json_object_size(ga))
        json_object_set(a->params, "ga", ga);
    if (json_array_size(warm))
        json_object_set(a->params, "warm_start", warm);
    if (json_object_size(curve_nodes) && !areas) {
        fprintf(stderr, "meshtune submit: --curve-nodes needs --areas\n");
        goto out;
    }
    if (areas)
        json_object_set_new(a->params, "areas",
                            json_pack("{s:O, s:O}", "select", areas, "curves", curve_nodes));
    {
        const json_t *size = json_object_get(metric, "size");
        const char *opt = relative_use(a->params, name, sizeof name);
        if (opt && !(json_number_value(size) > 0)) {
            fprintf(stderr, "meshtune submit: %s: a length relative to the size S needs "
                    "--size (or \"size\" in --metric)\n", opt);
            goto out;
        }
    }
    rc = EXIT_OK;
out:
    if (rc != EXIT_OK)
        client_submit_free(a);
    client_metric_args_free(&m);
    json_decref(metric);
    json_decref(vars);
    json_decref(fixed);
    json_decref(ga);
    json_decref(overrides);
    json_decref(warm);
    json_decref(areas);
    json_decref(curve_nodes);
    return rc;
}

int client_submit_needs_recommended(const json_t *params)
{
    return json_object_get(params, "variables") == NULL &&
           json_object_size(json_object_get(params, "fixed")) > 0;
}

int client_submit_recommended(const char *cmd, json_t *params, const json_t *adapters)
{
    static const char *const variable_fields[] = {"name", "min", "max", "bits", "values",
                                                  "relative"};
    const char *want = json_string_value(json_object_get(params, "adapter"));
    const json_t *fixed = json_object_get(params, "fixed"), *ad = NULL, *r;
    double size = json_number_value(json_object_get(json_object_get(params, "metric"), "size"));
    json_t *vars, *x;
    size_t i;
    int overlap = 0;

    json_array_foreach(json_object_get(adapters, "adapters"), i, x)
        if (!strcmp(json_string_value(json_object_get(x, "name")) ?: "", want ? want : "gmsh"))
            ad = x;
    if (!ad)
        return EXIT_OK; /* the daemon names the adapters it has */
    json_array_foreach(json_object_get(ad, "recommended"), i, r)
        overlap |= json_object_get(fixed, json_string_value(json_object_get(r, "name"))) != NULL;
    if (!overlap)
        return EXIT_OK; /* the daemon's own default is the same set */
    vars = json_array();
    json_array_foreach(json_object_get(ad, "recommended"), i, r) {
        json_t *v = json_object();
        if (json_object_get(fixed, json_string_value(json_object_get(r, "name"))) ||
            (json_is_true(json_object_get(r, "relative")) && !(size > 0))) {
            /* fixed by --set; or relative to a size the job does not have, which the daemon
             * leaves at the mesher's default too */
            json_decref(v);
            continue;
        }
        /* The normalized form adds type and default, which a request does not take. */
        for (size_t k = 0; k < sizeof variable_fields / sizeof variable_fields[0]; k++)
            if (json_object_get(r, variable_fields[k]))
                json_object_set(v, variable_fields[k],
                                json_object_get(r, variable_fields[k]));
        json_array_append_new(vars, v);
    }
    if (json_array_size(vars) == 0) {
        fprintf(stderr, "meshtune %s: --set fixes every recommended variable of adapter %s; "
                "name the ones to tune with --var\n", cmd, want ? want : "gmsh");
        json_decref(vars);
        return EXIT_USAGE;
    }
    json_object_set_new(params, "variables", vars);
    return EXIT_OK;
}

/* ---- history ---- */

void client_history_usage(FILE *f)
{
    fprintf(f,
            "usage: meshtune history GEOMETRY|SHA256 [--geometry-dir DIR] [--adapter A]\n"
            "          [--area TAG|NAME] [--limit N] [--order score|time] [--size S]\n"
            "          [--max-edge L|RS|none]\n"
            "          [--max-span-deg D] [--weights default|paper|NAME=W,...]\n"
            "          [--typical NAME=V,...]\n"
            "          [--metric SETTINGS.json] [--csv] [--connect ADDR] [--token-file FILE]\n"
            "          [--json]\n"
            "  the evaluations of a geometry across every job of the adapter (default gmsh),\n"
            "  re-scored under the metric given (default: the default metric, no size)\n"
            "  --geometry-dir DIR  GEOMETRY is a .geo sent with the files of DIR it names (a\n"
            "                bundle, as `meshtune submit --geometry-dir` sends it)\n"
            "  --area TAG|NAME  only the evaluations of that area of an area job (its surface\n"
            "                tag or its name)\n"
            "  --limit N     the best N (default 100, at most 10000)\n"
            "  --order       score: best first, failures last (the default); time: newest first\n"
            "  --size ... --metric  metric settings as `meshtune submit` takes them\n"
            "  --csv         a header row, then one row per evaluation: score, status and every\n"
            "                parameter\n" CLIENT_CONNECT_HELP);
}

void client_history_free(struct client_history *h)
{
    json_decref(h->params);
    h->params = NULL;
}

int client_history_args(int argc, char **argv, struct client_history *h)
{
    static const char cmd[] = "history";
    struct client_metric_args m;
    json_t *metric = NULL;
    int rc = EXIT_USAGE;

    memset(h, 0, sizeof *h);
    h->params = json_pack("{s:s}", "order", "score");
    client_metric_args_init(&m);
    for (int i = 1; i < argc; i++) {
        const char *v;
        long long n;
        int k = common_or_metric_opt(cmd, argc, argv, &i, &h->o, &m);
        if (k < 0)
            goto out;
        if (k)
            continue;
        if (client_opt_is(argv[i], "--adapter") || client_opt_is(argv[i], "--order")) {
            const char *key = argv[i][2] == 'a' ? "adapter" : "order";
            if (!(v = client_opt_value(cmd, argc, argv, &i)))
                goto out;
            if (key[0] == 'o' && strcmp(v, "score") && strcmp(v, "time")) {
                fprintf(stderr, "meshtune history: --order: expected score or time, got '%s'\n",
                        v);
                goto out;
            }
            json_object_set_new(h->params, key, json_string(v));
        } else if (client_opt_is(argv[i], "--limit")) {
            if (!(v = client_opt_value(cmd, argc, argv, &i)) ||
                client_parse_int(cmd, "--limit", v, 1, 10000, &n) < 0)
                goto out;
            json_object_set_new(h->params, "limit", json_integer(n));
        } else if (client_opt_is(argv[i], "--area")) {
            int tag;
            if (!(v = client_opt_value(cmd, argc, argv, &i)))
                goto out;
            /* A whole number is a surface tag, anything else an area's name. */
            tag = *v && v[strspn(v, "0123456789")] == '\0';
            if (tag && client_parse_int(cmd, "--area", v, 1, INT32_MAX, &n) < 0)
                goto out;
            json_object_set_new(h->params, "area", tag ? json_integer(n) : json_string(v));
        } else if (!strcmp(argv[i], "--csv")) {
            h->csv = 1;
        } else if (client_opt_is(argv[i], "--geometry-dir")) {
            if (!(h->geometry_dir = client_opt_value(cmd, argc, argv, &i)))
                goto out;
        } else if (argv[i][0] == '-' && argv[i][1]) {
            fprintf(stderr, "meshtune history: unknown option '%s'\n", argv[i]);
            client_history_usage(stderr);
            goto out;
        } else if (h->geometry) {
            fprintf(stderr, "meshtune history: one GEOMETRY only ('%s' is a second)\n", argv[i]);
            goto out;
        } else {
            h->geometry = argv[i];
        }
    }
    if (!h->geometry) {
        client_history_usage(stderr);
        goto out;
    }
    if (h->csv && h->o.json) {
        fprintf(stderr, "meshtune history: --csv and --json exclude each other\n");
        goto out;
    }
    if ((rc = client_metric_build(cmd, &m, &metric)) != EXIT_OK)
        goto out;
    if (metric)
        json_object_set(h->params, "metric", metric);
out:
    if (rc != EXIT_OK)
        client_history_free(h);
    client_metric_args_free(&m);
    json_decref(metric);
    return rc;
}

/* A CSV field: numbers in the shortest form that reads back the same, strings quoted when
 * they hold a separator, a quote or a line break, null as an empty field. */
static void csv_field(FILE *f, const json_t *v)
{
    if (json_is_integer(v)) {
        fprintf(f, "%" JSON_INTEGER_FORMAT, json_integer_value(v));
    } else if (json_is_real(v)) {
        char b[32];
        double x = json_real_value(v);
        for (int digits = 15; digits <= 17; digits++) {
            snprintf(b, sizeof b, "%.*g", digits, x);
            if (strtod(b, NULL) == x)
                break;
        }
        fputs(b, f);
    } else if (json_is_boolean(v)) {
        fputs(json_is_true(v) ? "true" : "false", f);
    } else if (json_is_string(v)) {
        const char *s = json_string_value(v);
        if (!s[strcspn(s, ",\"\r\n")]) {
            fputs(s, f);
            return;
        }
        fputc('"', f);
        for (; *s; s++) {
            if (*s == '"')
                fputc('"', f);
            fputc(*s, f);
        }
        fputc('"', f);
    }
}

void client_history_csv(FILE *f, const json_t *result)
{
    const json_t *evals = json_object_get(result, "evaluations"), *ev, *v;
    json_t *names = json_array(), *n;
    const char *key;
    size_t i, k;

    /* Every parameter any row has, in the order they first appear: evaluations of other
     * mesher versions or registries may have others. */
    json_array_foreach(evals, i, ev)
        json_object_foreach((json_t *)json_object_get(ev, "params"), key, v) {
            int seen = 0;
            json_array_foreach(names, k, n)
                seen |= !strcmp(json_string_value(n), key);
            if (!seen)
                json_array_append_new(names, json_string(key));
        }
    /* The area columns only when a row is an area's: other histories keep their header. */
    int areas = 0;
    json_array_foreach(evals, i, ev)
        areas |= json_is_object(json_object_get(ev, "area"));
    fputs(areas ? "score,status,area,area_name" : "score,status", f);
    json_array_foreach(names, k, n) {
        fputc(',', f);
        csv_field(f, n);
    }
    fputc('\n', f);
    json_array_foreach(evals, i, ev) {
        csv_field(f, json_object_get(ev, "score"));
        fputc(',', f);
        csv_field(f, json_object_get(ev, "status"));
        if (areas) {
            const json_t *a = json_object_get(ev, "area");
            fputc(',', f);
            csv_field(f, json_object_get(a, "surface"));
            fputc(',', f);
            csv_field(f, json_object_get(a, "name"));
        }
        json_array_foreach(names, k, n) {
            fputc(',', f);
            csv_field(f, json_object_get(json_object_get(ev, "params"), json_string_value(n)));
        }
        fputc('\n', f);
    }
    json_decref(names);
}
