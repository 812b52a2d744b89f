/* bench/ga_driver.c: the GA of ga/ as a line-oriented process, so bench/bench_optimizers.py
 * can run meshtune's optimizer through the same worker, metric and cache as Optuna's
 * samplers. It is the scheduler's loop without the daemon: seed the mesher's defaults,
 * ask a generation, have every new candidate evaluated, tell the results in candidate order
 * with their mesh hashes, until the GA stops. Not a benchmark itself (run-bench runs only
 * bench_*).
 *
 * stdin, first line: {"space": [{"name", "type": "real|int|categorical|bool", "min", "max",
 *   "values": N}...], "preset": "guided", "overrides": {"max_iterations": 90, ...},
 *   "seed": 1, "designs": [[values...]...], "observations": [{"values", "score"|null}...]}
 *   Overrides are numbers: a ga_config field each, "surrogate" 0 (Parzen) or 1 (the GP),
 *   "acquisition" 0 (the GP ranks the pool) or 1 (it climbs from the pool's best),
 *   "endgame" the share of the budget that refines the best meshes (0 off), "trust_region"
 *   0 or 1, "explore" 0 (uniform) or 1 (basins), "sweep" 0 (climbed) or 1 (held at the
 *   incumbent's reals and integers), "inert" 0 or 1 (predicted clones not meshed),
 *   "global_box" the global picks' box around the best evaluations (0 off).
 * stdout, per generation: {"ask": [{"index": i, "values": [...]}...]} (new candidates only);
 * stdin answers {"tell": [{"index": i, "score": x|null, "mesh_sha256": "..."|null}...]}.
 * At the end: {"done": STOP, "best": [...], "score": x, "meshes": n, "clones": c,
 *   "breed_ms": [mean, max]}: the CPU time of the tells that bred a generation.
 * Errors: one line on stderr naming what was wrong, exit status 1. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <jansson.h>

#include "../ga/ga.h"

/* This process's CPU time in milliseconds: what breeding costs, whatever else the machine runs. */
static double cpu_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec * 1e3 + (double)ts.tv_nsec / 1e6;
}

static void die(const char *what, const char *msg)
{
    fprintf(stderr, "ga_driver: %s: %s\n", what, msg);
    exit(1);
}

static json_t *read_line(const char *what)
{
    char *line = NULL;
    size_t cap = 0;
    json_error_t jerr;
    if (getline(&line, &cap, stdin) < 0)
        die(what, "end of input");
    json_t *j = json_loads(line, 0, &jerr);
    free(line);
    if (!j)
        die(what, jerr.text);
    return j;
}

static void write_line(json_t *j)
{
    char *s = json_dumps(j, JSON_COMPACT);
    if (!s)
        die("output", "out of memory");
    printf("%s\n", s);
    fflush(stdout);
    free(s);
    json_decref(j);
}

static void read_values(const json_t *arr, double *out, size_t n, const char *what)
{
    if (!json_is_array(arr) || json_array_size(arr) != n)
        die(what, "expected an array of one number per variable");
    for (size_t k = 0; k < n; k++) {
        if (!json_is_number(json_array_get(arr, k)))
            die(what, "expected numbers");
        out[k] = json_number_value(json_array_get(arr, k));
    }
}

static void override_config(struct ga_config *c, const json_t *ov)
{
    const char *key;
    json_t *v;
    json_object_foreach((json_t *)ov, key, v) {
        double x = json_number_value(v);
        if (!json_is_number(v) || x < 0)
            die("overrides", key);
        if (!strcmp(key, "max_iterations"))
            c->max_iterations = (size_t)x;
        else if (!strcmp(key, "max_generations"))
            c->max_generations = (unsigned)x;
        else if (!strcmp(key, "initial_population"))
            c->initial_population = (size_t)x;
        else if (!strcmp(key, "population"))
            c->population = (size_t)x;
        else if (!strcmp(key, "converge_n"))
            c->converge_n = (size_t)x;
        else if (!strcmp(key, "mutation"))
            c->mutation = x;
        else if (!strcmp(key, "guided"))
            c->guided = (unsigned)x;
        else if (!strcmp(key, "surrogate"))
            c->surrogate = x == 1 ? GA_SURROGATE_GP : GA_SURROGATE_PARZEN;
        else if (!strcmp(key, "acquisition"))
            c->acquisition = x == 1 ? GA_ACQUISITION_CLIMB : GA_ACQUISITION_POOL;
        else if (!strcmp(key, "endgame"))
            c->endgame = x;
        else if (!strcmp(key, "trust_region"))
            c->trust_region = x != 0;
        else if (!strcmp(key, "explore"))
            c->explore = x == 1 ? GA_EXPLORE_BASINS : GA_EXPLORE_UNIFORM;
        else if (!strcmp(key, "sweep"))
            c->sweep = x == 1 ? GA_SWEEP_HOLD : GA_SWEEP_CLIMB;
        else if (!strcmp(key, "inert"))
            c->inert = x != 0;
        else if (!strcmp(key, "global_box"))
            c->global_box = x;
        else
            die("overrides: unknown field", key);
    }
}

static unsigned ga_stats_generation(const struct ga *ga)
{
    struct ga_stats st;
    ga_stats(ga, &st);
    return st.generation;
}

int main(void)
{
    char err[256];
    json_t *setup = read_line("setup"), *list = json_object_get(setup, "space"), *v;
    size_t nvars = json_array_size(list), i;
    struct ga_var *vars = calloc(nvars ? nvars : 1, sizeof *vars);
    struct ga_config cfg;
    const char *preset = json_string_value(json_object_get(setup, "preset"));

    if (!nvars || !vars)
        die("setup", "\"space\" must be a non-empty array");
    json_array_foreach(list, i, v) {
        const char *type = json_string_value(json_object_get(v, "type"));
        vars[i].name = json_string_value(json_object_get(v, "name"));
        vars[i].min = json_number_value(json_object_get(v, "min"));
        vars[i].max = json_number_value(json_object_get(v, "max"));
        vars[i].nvalues = (unsigned)json_integer_value(json_object_get(v, "values"));
        if (!type)
            die("space", "a variable without \"type\"");
        vars[i].type = !strcmp(type, "real") ? GA_REAL : !strcmp(type, "int") ? GA_INT
                       : !strcmp(type, "categorical") ? GA_CATEGORICAL : GA_BOOL;
    }
    struct ga_space space = {vars, nvars};
    if (ga_config_preset(preset ? preset : "guided", &cfg) < 0)
        die("preset", preset ? preset : "?");
    override_config(&cfg, json_object_get(setup, "overrides"));
    struct ga *ga = ga_new(&space, &cfg, (uint64_t)json_integer_value(json_object_get(setup, "seed")),
                           err, sizeof err);
    if (!ga)
        die("ga_new", err);
    double *x = malloc(nvars * sizeof *x);
    json_array_foreach(json_object_get(setup, "observations"), i, v) {
        read_values(json_object_get(v, "values"), x, nvars, "observations");
        const json_t *s = json_object_get(v, "score");
        if (ga_observe(ga, x, json_number_value(s), json_is_null(s), err, sizeof err) < 0)
            die("observation", err);
    }
    json_array_foreach(json_object_get(setup, "designs"), i, v) {
        read_values(v, x, nvars, "designs");
        if (ga_seed_design(ga, x, err, sizeof err) < 0)
            die("design", err);
    }

    double breed_sum = 0, breed_max = 0;
    unsigned breeds = 0;
    while (ga_done(ga) == GA_RUNNING) {
        const struct ga_candidate *c;
        size_t n;
        json_t *ask = json_array();
        ga_ask(ga, &c, &n);
        for (size_t k = 0; k < n; k++) {
            if (c[k].clone != GA_CLONE_NONE)
                continue;
            json_t *vals = json_array();
            for (size_t d = 0; d < nvars; d++)
                json_array_append_new(vals, json_real(c[k].values[d]));
            json_array_append_new(ask, json_pack("{s:I,s:o}", "index", (json_int_t)k,
                                                 "values", vals));
        }
        write_line(json_pack("{s:o}", "ask", ask));
        json_t *answer = read_line("tell"), *t;
        unsigned generation = ga_stats_generation(ga);
        double t0 = cpu_ms();
        json_array_foreach(json_object_get(answer, "tell"), i, t) {
            const json_t *s = json_object_get(t, "score");
            if (ga_tell_mesh(ga, (size_t)json_integer_value(json_object_get(t, "index")),
                             json_number_value(s), json_is_null(s), 0,
                             json_string_value(json_object_get(t, "mesh_sha256")), err,
                             sizeof err) < 0)
                die("tell", err);
        }
        if (ga_done(ga) == GA_RUNNING && ga_stats_generation(ga) != generation) {
            double ms = cpu_ms() - t0; /* the last tell bred the next generation */
            breed_sum += ms;
            breed_max = ms > breed_max ? ms : breed_max;
            breeds++;
        }
        json_decref(answer);
    }

    struct ga_stats st;
    double best = 0;
    json_t *bv = json_array();
    ga_stats(ga, &st);
    if (ga_best(ga, x, &best) == 0)
        for (size_t d = 0; d < nvars; d++)
            json_array_append_new(bv, json_real(x[d]));
    write_line(json_pack("{s:s,s:o,s:f,s:I,s:I,s:[f,f]}", "done", ga_stop_name(ga_done(ga)),
                         "best", bv, "score", best, "meshes", (json_int_t)st.meshes, "clones",
                         (json_int_t)st.clones, "breed_ms", breeds ? breed_sum / breeds : 0.0,
                         breed_max));
    ga_free(ga);
    free(x);
    free(vars);
    json_decref(setup);
    return 0;
}
