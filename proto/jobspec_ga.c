/* jobspec_ga.c: a job's GA settings — params.ga (a preset and its overrides) into the spec's
 * "ga", and back into the GA's own types (proto/jobspec.h). */
#include "jobspec.h"

#include <stdio.h>
#include <string.h>

#include "jobspec_int.h"


static const char *const preset_names[] = {"fast", "medium", "slow", "guided", "paper-fast",
                                            "paper-medium", "paper-slow", NULL};
/* A job without a preset gets the model-guided one: on meshes the paper's presets spend a small
 * budget where nothing is learnt (ga/README.md, "Model-guided breeding"). */
#define PRESET_DEFAULT 3 /* preset_names[3] */
static const char *const selection_names[] = {"roulette", "tournament", NULL};
/* enum ga_surrogate's values, in order */
static const char *const surrogate_names[] = {"parzen", "gp", NULL};
/* enum ga_acquisition's values, in order */
static const char *const acquisition_names[] = {"pool", "climb", NULL};
/* enum ga_explore's values, in order */
static const char *const explore_names[] = {"uniform", "basins", NULL};
/* enum ga_sweep's values, in order */
static const char *const sweep_names[] = {"climb", "hold", NULL};
static const char *const ga_fields[] = {"preset", "overrides", NULL};
static const char *const override_fields[] = {
    "initial_population", "population", "max_generations", "crossover", "mutation",
    "converge_n", "converge_tol", "max_iterations", "selection", "tournament_size",
    "stratified", "clone_retries", "guided", "surrogate", "acquisition", "endgame",
    "trust_region", "explore", "sweep", "inert", "global_box", NULL};

static json_t *ga_to_spec(const char *preset, const struct ga_config *c)
{
    return json_pack("{s:s, s:I, s:I, s:I, s:f, s:f, s:I, s:f, s:I, s:s, s:I, s:b, s:I, s:I, "
                     "s:s, s:s, s:f, s:b, s:s, s:s, s:b, s:f}",
                     "preset", preset, "initial_population", (json_int_t)c->initial_population,
                     "population", (json_int_t)c->population, "max_generations",
                     (json_int_t)c->max_generations, "crossover", c->crossover, "mutation",
                     c->mutation, "converge_n", (json_int_t)c->converge_n, "converge_tol",
                     c->converge_tol, "max_iterations", (json_int_t)c->max_iterations,
                     "selection", selection_names[c->selection], "tournament_size",
                     (json_int_t)c->tournament_size, "stratified", c->stratified,
                     "clone_retries", (json_int_t)c->clone_retries, "guided",
                     (json_int_t)c->guided, "surrogate", surrogate_names[c->surrogate],
                     "acquisition", acquisition_names[c->acquisition], "endgame", c->endgame,
                     "trust_region", c->trust_region, "explore", explore_names[c->explore],
                     "sweep", sweep_names[c->sweep], "inert", c->inert, "global_box",
                     c->global_box);
}

json_t *jobspec_ga_normalize(const json_t *ga, struct rpc_error *e)
{
    static const char where[] = "params.ga.overrides";
    const json_t *ov = NULL;
    struct ga_config c;
    json_int_t i;
    double d;
    int k, preset = PRESET_DEFAULT, rc;
    json_t *out;

    if (ga && !json_is_object(ga)) {
        rpc_error_set(e, RPC_INVALID_PARAMS, "params.ga", "params.ga: expected an object "
                      "{preset, overrides}");
        return NULL;
    }
    if (rpc_check_fields(ga, "params.ga", ga_fields, e) < 0 ||
        rpc_get_enum(ga, "params.ga", "preset", RPC_OPTIONAL, preset_names, &preset, e) < 0 ||
        rpc_get_object(ga, "params.ga", "overrides", RPC_OPTIONAL, &ov, e) < 0 ||
        rpc_check_fields(ov, where, override_fields, e) < 0)
        return NULL;
    ga_config_preset(preset_names[preset], &c);

#define OV_INT(name, lo, hi)                                                                   \
    if ((rc = rpc_get_int(ov, where, #name, RPC_OPTIONAL, lo, hi, &i, e)) < 0)                 \
        return NULL;                                                                           \
    if (rc == 0)                                                                               \
        c.name = (__typeof__(c.name))i;
#define OV_NUM(name, lo, hi)                                                                   \
    if ((rc = rpc_get_number(ov, where, #name, RPC_OPTIONAL, lo, hi, &d, e)) < 0)              \
        return NULL;                                                                           \
    if (rc == 0)                                                                               \
        c.name = d;
    OV_INT(initial_population, 1, 10000)
    OV_INT(population, 1, 10000)
    OV_INT(max_generations, 1, 10000)
    OV_NUM(crossover, 0, 1)
    OV_NUM(mutation, 0, 1)
    OV_INT(converge_n, 0, 10000)
    OV_NUM(converge_tol, 0, 1e300)
    OV_INT(max_iterations, 0, 1000000)
    OV_INT(tournament_size, 1, 1000)
    OV_INT(clone_retries, 0, 100)
    OV_INT(guided, 0, 10000)
    OV_NUM(endgame, 0, 0.9)
    OV_NUM(global_box, 0, 1)
#undef OV_INT
#undef OV_NUM
    if ((rc = rpc_get_enum(ov, where, "selection", RPC_OPTIONAL, selection_names, &k, e)) < 0)
        return NULL;
    if (rc == 0)
        c.selection = k ? GA_TOURNAMENT : GA_ROULETTE;
    if ((rc = rpc_get_bool(ov, where, "stratified", RPC_OPTIONAL, &k, e)) < 0)
        return NULL;
    if (rc == 0)
        c.stratified = k;
    if ((rc = rpc_get_enum(ov, where, "surrogate", RPC_OPTIONAL, surrogate_names, &k, e)) < 0)
        return NULL;
    if (rc == 0)
        c.surrogate = k ? GA_SURROGATE_GP : GA_SURROGATE_PARZEN;
    if ((rc = rpc_get_enum(ov, where, "acquisition", RPC_OPTIONAL, acquisition_names, &k,
                           e)) < 0)
        return NULL;
    if (rc == 0)
        c.acquisition = k ? GA_ACQUISITION_CLIMB : GA_ACQUISITION_POOL;
    if ((rc = rpc_get_bool(ov, where, "trust_region", RPC_OPTIONAL, &k, e)) < 0)
        return NULL;
    if (rc == 0)
        c.trust_region = k;
    if ((rc = rpc_get_enum(ov, where, "explore", RPC_OPTIONAL, explore_names, &k, e)) < 0)
        return NULL;
    if (rc == 0)
        c.explore = k ? GA_EXPLORE_BASINS : GA_EXPLORE_UNIFORM;
    if ((rc = rpc_get_enum(ov, where, "sweep", RPC_OPTIONAL, sweep_names, &k, e)) < 0)
        return NULL;
    if (rc == 0)
        c.sweep = k ? GA_SWEEP_HOLD : GA_SWEEP_CLIMB;
    if ((rc = rpc_get_bool(ov, where, "inert", RPC_OPTIONAL, &k, e)) < 0)
        return NULL;
    if (rc == 0)
        c.inert = k;
    if (!(out = ga_to_spec(preset_names[preset], &c)))
        rpc_error_set(e, RPC_INTERNAL_ERROR, NULL, "out of memory");
    return out;
}

/* ---- using a normalized spec ---- */

int jobspec_ga_space(const json_t *spec, struct ga_var *vars, size_t cap, size_t *n)
{
    const json_t *list = json_object_get(spec, "variables");
    size_t i;
    json_t *v;

    if (!json_is_array(list) || json_array_size(list) > cap)
        return -1;
    json_array_foreach(list, i, v) {
        const char *type = json_string_value(json_object_get(v, "type"));
        struct ga_var *g = &vars[i];
        memset(g, 0, sizeof *g);
        g->name = json_string_value(json_object_get(v, "name"));
        g->bits = (unsigned)json_integer_value(json_object_get(v, "bits"));
        if (!g->name || !type)
            return -1;
        if (!strcmp(type, "real") || !strcmp(type, "int")) {
            g->type = type[0] == 'r' ? GA_REAL : GA_INT;
            g->min = json_number_value(json_object_get(v, "min"));
            g->max = json_number_value(json_object_get(v, "max"));
        } else if (!strcmp(type, "categorical")) {
            g->type = GA_CATEGORICAL;
            g->nvalues = (unsigned)json_array_size(json_object_get(v, "values"));
        } else if (!strcmp(type, "bool")) {
            g->type = GA_BOOL;
        } else {
            return -1;
        }
    }
    *n = json_array_size(list);
    return 0;
}

int jobspec_ga_config(const json_t *spec, struct ga_config *c)
{
    const json_t *g = json_object_get(spec, "ga");
    const char *sel = json_string_value(json_object_get(g, "selection"));
    if (!json_is_object(g) || !sel)
        return -1;
    memset(c, 0, sizeof *c);
#define GET_INT(name) c->name = (__typeof__(c->name))json_integer_value(json_object_get(g, #name))
#define GET_NUM(name) c->name = json_number_value(json_object_get(g, #name))
    GET_INT(initial_population);
    GET_INT(population);
    GET_INT(max_generations);
    GET_NUM(crossover);
    GET_NUM(mutation);
    GET_INT(converge_n);
    GET_NUM(converge_tol);
    GET_INT(max_iterations);
    GET_INT(tournament_size);
    GET_INT(clone_retries);
    GET_INT(guided); /* absent in specs stored before guided breeding: 0, the paper's */
#undef GET_INT
#undef GET_NUM
    c->stratified = json_is_true(json_object_get(g, "stratified"));
    c->selection = !strcmp(sel, "tournament") ? GA_TOURNAMENT : GA_ROULETTE;
    /* absent in specs stored before the Gaussian process: the Parzen ranking */
    const char *sur = json_string_value(json_object_get(g, "surrogate"));
    c->surrogate = sur && !strcmp(sur, "gp") ? GA_SURROGATE_GP : GA_SURROGATE_PARZEN;
    /* absent in specs stored before the climbed acquisition: the pool's ranking */
    const char *acq = json_string_value(json_object_get(g, "acquisition"));
    c->acquisition = acq && !strcmp(acq, "climb") ? GA_ACQUISITION_CLIMB : GA_ACQUISITION_POOL;
    /* absent in specs stored before the endgame, the trust region and the basins' explore
     * pick: all three off */
    c->endgame = json_number_value(json_object_get(g, "endgame"));
    c->trust_region = json_is_true(json_object_get(g, "trust_region"));
    const char *exp = json_string_value(json_object_get(g, "explore"));
    c->explore = exp && !strcmp(exp, "basins") ? GA_EXPLORE_BASINS : GA_EXPLORE_UNIFORM;
    /* absent in specs stored before the held sweep and the inert-clone prediction: the
     * climbed sweep, no prediction */
    const char *sw = json_string_value(json_object_get(g, "sweep"));
    c->sweep = sw && !strcmp(sw, "hold") ? GA_SWEEP_HOLD : GA_SWEEP_CLIMB;
    c->inert = json_is_true(json_object_get(g, "inert"));
    /* absent in specs stored before the global picks' box: none */
    c->global_box = json_number_value(json_object_get(g, "global_box"));
    return 0;
}
