/* ga/ga.c: the generational loop of the paper's genetic algorithm (section 4): presets, the
 * GA's construction, asking and telling, elitist survivor selection, convergence and the stop
 * rules. How a generation is built (first generation, breeding, guided picks) is ga/breed.c;
 * operators are in ga/ops.c, encoding in ga/codec.c, state files in ga/json.c. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "codec.h"
#include "ga_int.h"
#include "model.h"
#include "ops.h"

int ga_error(char *err, size_t errlen, int code, const char *fmt, ...)
{
    if (err && errlen) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err, errlen, fmt, ap);
        va_end(ap);
    }
    return code;
}

const char *ga_strerror(int code)
{
    switch (code) {
    case 0: return "success";
    case GA_EINVAL: return "invalid argument";
    case GA_ENOMEM: return "out of memory";
    case GA_ESTATE: return "not allowed in the current state";
    case GA_ENOENT: return "no such entry";
    }
    return "unknown error";
}

const char *ga_stop_name(enum ga_stop stop)
{
    switch (stop) {
    case GA_RUNNING: return "running";
    case GA_CONVERGED: return "converged";
    case GA_MAX_GENERATIONS: return "max_generations";
    case GA_MAX_ITERATIONS: return "max_iterations";
    }
    return "unknown";
}

/* ---- presets ---- */

struct preset {
    const char *name;
    struct ga_config cfg;
};

/* Beyond the paper, chosen with bench/bench_ga.c over 200 seeds (ga/README.md): stratified
 * sampling of generation 1 and one bit flip for a clone child. More retries did worse. */
#define PRESET_STRATIFIED 1
#define PRESET_RETRIES 1

/* paper Table 1: initial population, subsequent population, generations, crossover,
 * mutation, convergence (n within tol), maximum iterations. */
#define PAPER_PRESET(init, pop, pc, pm, conv_n, maxit)                                         \
    {                                                                                          \
        .initial_population = init, .population = pop, .max_generations = 20,                 \
        .crossover = pc, .mutation = pm, .converge_n = conv_n, .converge_tol = 0.1,            \
        .max_iterations = maxit, .selection = GA_ROULETTE, .tournament_size = 2,               \
        .stratified = PRESET_STRATIFIED, .clone_retries = PRESET_RETRIES, .guided = 0          \
    }

/* Beyond the paper, chosen with bench/bench_optimizers.py on Gmsh and bench/bench_ga.c on
 * the synthetic objective (ga/README.md, "Model-guided breeding"): 10 stratified individuals
 * first (Optuna's TPE also starts with 10 random trials), then generations of 4 chosen from
 * 24 candidates each, ranked by the Gaussian process of ga/gp.c and each pick climbed from
 * there (the Parzen ranking of ga/model.c is surrogate = GA_SURROGATE_PARZEN, the fixed
 * pool's ranking acquisition = GA_ACQUISITION_POOL), and the last third of the budget spent
 * refining the best three basins (the endgame: with the adapter's start designs in generation
 * 1 a run is mostly in the best basin by then). The budget, not a convergence rule, ends
 * the run: on meshes the paper's rule stopped most jobs on a plateau of near-equal meshes
 * long before they stopped improving. max_generations only bounds the loop. */
static const struct preset presets[] = {
    {.name = "fast", .cfg = PAPER_PRESET(20, 10, 1.00, 0.001, 5, 50)},
    {.name = "medium", .cfg = PAPER_PRESET(40, 20, 1.00, 0.001, 5, 90)},
    {.name = "slow", .cfg = PAPER_PRESET(60, 30, 0.80, 0.05, 7, 400)},
    /* the same three under names that say where they come from */
    {.name = "paper-fast", .cfg = PAPER_PRESET(20, 10, 1.00, 0.001, 5, 50)},
    {.name = "paper-medium", .cfg = PAPER_PRESET(40, 20, 1.00, 0.001, 5, 90)},
    {.name = "paper-slow", .cfg = PAPER_PRESET(60, 30, 0.80, 0.05, 7, 400)},
    {.name = "guided",
     .cfg = {.initial_population = 10, .population = 4, .max_generations = 10000,
             .crossover = 1.0, .mutation = 0.02, .converge_n = 0, .converge_tol = 0.1,
             .max_iterations = 90, .selection = GA_ROULETTE, .tournament_size = 2,
             .stratified = 1, .clone_retries = 1, .guided = 24,
             .surrogate = GA_SURROGATE_GP, .acquisition = GA_ACQUISITION_CLIMB, .endgame = 0.33}},
};

int ga_config_preset(const char *name, struct ga_config *cfg)
{
    for (size_t i = 0; name && i < sizeof presets / sizeof presets[0]; i++) {
        if (strcmp(name, presets[i].name) == 0) {
            *cfg = presets[i].cfg;
            return 0;
        }
    }
    return GA_EINVAL;
}

/* ---- construction ---- */

static int check_space(const struct ga_space *space, char *err, size_t errlen)
{
    if (!space || !space->vars || space->nvars == 0)
        return ga_error(err, errlen, GA_EINVAL, "the design space has no variables");
    for (size_t i = 0; i < space->nvars; i++) {
        const struct ga_var *v = &space->vars[i];
        const char *name = v->name ? v->name : "?";
        unsigned bits = ga_codec_bits(v);
        if (!v->name || !v->name[0])
            return ga_error(err, errlen, GA_EINVAL, "variable %zu has no name", i);
        if (bits > GA_BITS_MAX)
            return ga_error(err, errlen, GA_EINVAL, "variable \"%s\": %u bits, at most %d",
                            name, bits, GA_BITS_MAX);
        switch (v->type) {
        case GA_INT:
            if (v->min != round(v->min) || v->max != round(v->max))
                return ga_error(err, errlen, GA_EINVAL,
                                "variable \"%s\": integer bounds must be integers", name);
            /* fall through */
        case GA_REAL:
            if (!isfinite(v->min) || !isfinite(v->max) || v->min > v->max)
                return ga_error(err, errlen, GA_EINVAL,
                                "variable \"%s\": bounds [%g, %g] are not a finite range",
                                name, v->min, v->max);
            break;
        case GA_CATEGORICAL:
            if (v->nvalues < 1 || (uint64_t)v->nvalues > ((uint64_t)1 << bits))
                return ga_error(err, errlen, GA_EINVAL,
                                "variable \"%s\": %u values do not fit %u bits (1 .. %llu)",
                                name, v->nvalues, bits,
                                (unsigned long long)((uint64_t)1 << bits));
            break;
        case GA_BOOL:
            break;
        default:
            return ga_error(err, errlen, GA_EINVAL, "variable \"%s\": unknown type %d",
                            name, (int)v->type);
        }
    }
    return 0;
}

static int check_config(const struct ga_config *c, char *err, size_t errlen)
{
    if (!c)
        return ga_error(err, errlen, GA_EINVAL, "no configuration");
    if (c->initial_population < 1 || c->population < 1)
        return ga_error(err, errlen, GA_EINVAL, "population sizes must be at least 1");
    if (c->max_generations < 1)
        return ga_error(err, errlen, GA_EINVAL, "max_generations must be at least 1");
    if (!(c->crossover >= 0 && c->crossover <= 1))
        return ga_error(err, errlen, GA_EINVAL, "crossover probability %g is not in [0, 1]",
                        c->crossover);
    if (!(c->mutation >= 0 && c->mutation <= 1))
        return ga_error(err, errlen, GA_EINVAL, "mutation probability %g is not in [0, 1]",
                        c->mutation);
    if (!(c->converge_tol >= 0) || !isfinite(c->converge_tol))
        return ga_error(err, errlen, GA_EINVAL, "convergence tolerance %g is not >= 0",
                        c->converge_tol);
    if (c->selection != GA_ROULETTE && c->selection != GA_TOURNAMENT)
        return ga_error(err, errlen, GA_EINVAL, "unknown selection %d", (int)c->selection);
    if (c->surrogate != GA_SURROGATE_PARZEN && c->surrogate != GA_SURROGATE_GP)
        return ga_error(err, errlen, GA_EINVAL, "unknown surrogate %d", (int)c->surrogate);
    if (c->acquisition != GA_ACQUISITION_POOL && c->acquisition != GA_ACQUISITION_CLIMB)
        return ga_error(err, errlen, GA_EINVAL, "unknown acquisition %d", (int)c->acquisition);
    if (c->explore != GA_EXPLORE_UNIFORM && c->explore != GA_EXPLORE_BASINS)
        return ga_error(err, errlen, GA_EINVAL, "unknown explore %d", (int)c->explore);
    if (!(c->global_box >= 0 && c->global_box <= 1))
        return ga_error(err, errlen, GA_EINVAL, "global_box share %g is not in [0, 1]",
                        c->global_box);
    if (c->sweep != GA_SWEEP_CLIMB && c->sweep != GA_SWEEP_HOLD)
        return ga_error(err, errlen, GA_EINVAL, "unknown sweep %d", (int)c->sweep);
    if (!(c->endgame >= 0 && c->endgame <= 0.9))
        return ga_error(err, errlen, GA_EINVAL, "endgame share %g is not in [0, 0.9]",
                        c->endgame);
    if (c->selection == GA_TOURNAMENT && c->tournament_size < 1)
        return ga_error(err, errlen, GA_EINVAL, "tournament size must be at least 1");
    /* Bound what the arrays below are sized from, so a state file cannot ask for terabytes. */
    if (c->clone_retries > 10000)
        return ga_error(err, errlen, GA_EINVAL, "clone_retries above 10000");
    if (c->guided > 10000)
        return ga_error(err, errlen, GA_EINVAL, "guided above 10000");
    if (c->initial_population > 1000000 || c->population > 1000000 || c->converge_n > 1000000)
        return ga_error(err, errlen, GA_EINVAL, "population or convergence sizes above 1000000");
    return 0;
}

static int group_init(struct ga_group *g, size_t cap, size_t nbits, size_t nvars)
{
    g->n = 0;
    g->cap = cap;
    g->genes = calloc(cap, nbits);
    g->values = calloc(cap * nvars, sizeof *g->values);
    g->score = calloc(cap, sizeof *g->score);
    g->failed = calloc(cap, sizeof *g->failed);
    return g->genes && g->values && g->score && g->failed ? 0 : GA_ENOMEM;
}

static void group_free(struct ga_group *g)
{
    free(g->genes);
    free(g->values);
    free(g->score);
    free(g->failed);
}

void ga_free(struct ga *ga)
{
    if (!ga)
        return;
    for (size_t i = 0; ga->vars && i < ga->nvars; i++)
        free((char *)ga->vars[i].name);
    free(ga->vars);
    free(ga->seeds);
    group_free(&ga->parents);
    group_free(&ga->spare);
    group_free(&ga->gen);
    free(ga->cand);
    free(ga->hvalues);
    free(ga->hscore);
    free(ga->hfailed);
    free(ga->hexternal);
    free(ga->hprior);
    free(ga->hmesh);
    free(ga->hhasmesh);
    free(ga->changed);
    free(ga->table);
    free(ga->order);
    free(ga->scratch);
    free(ga->children);
    free(ga->child_values);
    free(ga->topn);
    free(ga->topidx);
    free(ga);
}

struct ga *ga_alloc(const struct ga_space *space, const struct ga_config *cfg,
                    char *err, size_t errlen)
{
    struct ga *ga;
    size_t gencap, poolcap;

    if (check_space(space, err, errlen) < 0 || check_config(cfg, err, errlen) < 0)
        return NULL;
    ga = calloc(1, sizeof *ga);
    if (!ga)
        goto nomem;
    ga->nvars = space->nvars;
    ga->vars = calloc(space->nvars, sizeof *ga->vars);
    if (!ga->vars)
        goto nomem;
    for (size_t i = 0; i < space->nvars; i++) {
        ga->vars[i] = space->vars[i];
        ga->vars[i].bits = ga_codec_bits(&space->vars[i]);
        if (ga->vars[i].type == GA_BOOL)
            ga->vars[i].nvalues = 2;
        else if (ga->vars[i].type != GA_CATEGORICAL)
            ga->vars[i].nvalues = 0;
        ga->vars[i].name = strdup(space->vars[i].name);
        if (!ga->vars[i].name)
            goto nomem;
        ga->nbits += ga->vars[i].bits;
    }
    ga->space.vars = ga->vars;
    ga->space.nvars = ga->nvars;
    ga->cfg = *cfg;
    ga->best = SIZE_MAX;

    gencap = cfg->initial_population > cfg->population ? cfg->initial_population
                                                        : cfg->population;
    poolcap = cfg->population + gencap;
    if (group_init(&ga->parents, cfg->population, ga->nbits, ga->nvars) < 0 ||
        group_init(&ga->spare, cfg->population, ga->nbits, ga->nvars) < 0 ||
        group_init(&ga->gen, gencap, ga->nbits, ga->nvars) < 0)
        goto nomem;
    ga->cand = calloc(gencap, sizeof *ga->cand);
    ga->seeds = calloc(cfg->initial_population * ga->nvars, sizeof *ga->seeds);
    ga->order = calloc(2 * poolcap, sizeof *ga->order);
    ga->topn = calloc(cfg->converge_n ? cfg->converge_n : 1, sizeof *ga->topn);
    ga->topidx = calloc(cfg->converge_n ? cfg->converge_n : 1, sizeof *ga->topidx);
    ga->scratch = calloc(poolcap, sizeof *ga->scratch);
    ga->children = calloc(2, ga->nbits);
    ga->child_values = calloc(ga->nvars, sizeof *ga->child_values);
    if (!ga->cand || !ga->seeds || !ga->order || !ga->scratch || !ga->children || !ga->child_values ||
        !ga->topn || !ga->topidx)
        goto nomem;
    return ga;

nomem:
    ga_free(ga);
    ga_error(err, errlen, GA_ENOMEM, "out of memory");
    return NULL;
}

struct ga *ga_new(const struct ga_space *space, const struct ga_config *cfg, uint64_t seed,
                  char *err, size_t errlen)
{
    struct ga *ga = ga_alloc(space, cfg, err, errlen);
    if (ga)
        ga_rng_seed(&ga->rng, seed);
    return ga;
}

size_t ga_nvars(const struct ga *ga)
{
    return ga->nvars;
}

/* ---- the end of a generation ---- */

static int pool_score(const struct ga *ga, size_t i, double *score)
{
    if (i < ga->parents.n) {
        *score = ga->parents.score[i];
        return ga->parents.failed[i];
    }
    *score = ga->cand[i - ga->parents.n].score;
    return ga->cand[i - ga->parents.n].failed;
}

static const double *pool_values(const struct ga *ga, size_t i)
{
    if (i < ga->parents.n)
        return &ga->parents.values[i * ga->nvars];
    return &ga->gen.values[(i - ga->parents.n) * ga->nvars];
}

static const uint8_t *pool_genes(const struct ga *ga, size_t i)
{
    if (i < ga->parents.n)
        return &ga->parents.genes[i * ga->nbits];
    return &ga->gen.genes[(i - ga->parents.n) * ga->nbits];
}

/* Successes before failures, then lower score. Equal keys keep pool order (the sort is
 * stable), so on a tie a parent stays ahead of its child and older ahead of newer. */
static int pool_before(const struct ga *ga, size_t a, size_t b)
{
    double sa, sb;
    int fa = pool_score(ga, a, &sa), fb = pool_score(ga, b, &sb);
    if (fa != fb)
        return !fa;
    return !fa && sa < sb;
}

static int pool_before_cb(const void *ga, size_t a, size_t b)
{
    return pool_before(ga, a, b);
}

/* paper: "Each generation of children was compared to the generation of parents and the
 * best of the group is selected to be parents for the generation to follow."
 * Beyond the paper: a parameter set is kept once. A child that is a clone of its parent
 * would otherwise take a second parent slot, and with elitism the parents collapse onto
 * copies of the best within a few generations (only clones are bred, nothing is learnt).
 * Duplicates fill the remaining slots only when there are not enough distinct sets. */
static void select_survivors(struct ga *ga)
{
    size_t n = ga->parents.n + ga->gen.n;
    size_t *idx = ga->order, *buf = ga->order + n;
    size_t want = ga->cfg.population, kept = 0, nskipped = 0;
    struct ga_group *next = &ga->spare;

    for (size_t i = 0; i < n; i++)
        idx[i] = i;
    ga_ops_sort(idx, buf, n, pool_before_cb, ga);

    /* First pass picks distinct sets into the front of idx; skipped ones go to buf. */
    for (size_t i = 0; i < n; i++) {
        int dup = 0;
        for (size_t k = 0; k < kept && !dup; k++)
            dup = ga_history_same(pool_values(ga, idx[k]), pool_values(ga, idx[i]), ga->nvars);
        if (dup)
            buf[nskipped++] = idx[i];
        else
            idx[kept++] = idx[i];
    }
    for (size_t i = 0; i < nskipped && kept < n; i++)
        idx[kept++] = buf[i];

    next->n = want < n ? want : n;
    for (size_t k = 0; k < next->n; k++) {
        size_t i = idx[k];
        memcpy(&next->genes[k * ga->nbits], pool_genes(ga, i), ga->nbits);
        memcpy(&next->values[k * ga->nvars], pool_values(ga, i), ga->nvars * sizeof(double));
        next->failed[k] = pool_score(ga, i, &next->score[k]);
    }
    struct ga_group tmp = ga->parents;
    ga->parents = ga->spare;
    ga->spare = tmp;
}

/* paper Table 1: "the C code sorts the entire history and checks the best n values to see
 * if they are within a numerical tolerance. Clones are not counted." The history holds each
 * parameter set once, so clones are not counted by construction; failures and observations
 * from elsewhere are left out. Beyond the paper: a clone is also a second parameter set that
 * gave a mesh already scored (same mesh_sha256, ga_tell_mesh). Many Gmsh settings give the
 * same mesh, and counting its copies met the tolerance on a single mesh. Same mesh means
 * same score, so looking for the mesh among the best kept so far is enough. */
static int converged(struct ga *ga)
{
    size_t want = ga->cfg.converge_n, have = 0;
    double *top = ga->topn; /* the `have` smallest scores so far, ascending */
    size_t *idx = ga->topidx;

    if (want == 0)
        return 0;
    for (size_t h = 0; h < ga->nhist; h++) {
        if (ga->hfailed[h] || ga->hprior[h])
            continue;
        double s = ga->hscore[h];
        if (have == want && s >= top[have - 1])
            continue;
        int same_mesh = 0;
        for (size_t k = 0; k < have && ga->hhasmesh[h] && !same_mesh; k++)
            same_mesh = ga->hhasmesh[idx[k]] &&
                        memcmp(&ga->hmesh[idx[k] * 32], &ga->hmesh[h * 32], 32) == 0;
        if (same_mesh)
            continue;
        size_t k = have < want ? have++ : have - 1;
        while (k > 0 && top[k - 1] > s) {
            top[k] = top[k - 1];
            idx[k] = idx[k - 1];
            k--;
        }
        top[k] = s;
        idx[k] = h;
    }
    return have == want && top[want - 1] - top[0] <= ga->cfg.converge_tol;
}

static enum ga_stop stop_reason(struct ga *ga)
{
    if (converged(ga))
        return GA_CONVERGED;
    /* paper Table 1: "Once the actual number of meshes generated exceeds this value, the
     * macro restores the best". We stop on reaching the value, which matches Table 2's fast
     * runs ending at exactly 50 (20 + 3 x 10) with a maximum of 50; cut_to_budget keeps
     * the last generation from overshooting it. */
    if (ga->cfg.max_iterations && ga->meshes >= ga->cfg.max_iterations)
        return GA_MAX_ITERATIONS;
    if (ga->generation >= ga->cfg.max_generations)
        return GA_MAX_GENERATIONS;
    return GA_RUNNING;
}

/* Called when every candidate of the generation is known. A bred generation made only of
 * history clones is complete at once; it still counts as a generation, which is what ends a
 * run whose population has collapsed. */
static void complete_generation(struct ga *ga)
{
    for (;;) {
        select_survivors(ga);
        ga->stop = stop_reason(ga);
        if (ga->stop != GA_RUNNING)
            return;
        ga->generation++;
        ga_breed(ga);
        if (ga->untold > 0)
            return;
    }
}

/* ---- the public loop ---- */

/* Values from a caller: each in its variable's domain, or an error naming the variable. */
static int check_values(const struct ga *ga, const double *values, char *err, size_t errlen)
{
    for (size_t k = 0; k < ga->nvars; k++) {
        const struct ga_var *v = &ga->vars[k];
        uint32_t gene;
        if (ga_codec_encode(v, values[k], &gene) < 0) {
            if (v->type == GA_REAL || v->type == GA_INT)
                return ga_error(err, errlen, GA_EINVAL, "variable \"%s\": %g is not %s in "
                                "[%g, %g]", v->name, values[k],
                                v->type == GA_INT ? "an integer" : "a value", v->min, v->max);
            return ga_error(err, errlen, GA_EINVAL, "variable \"%s\": %g is not an index "
                            "0 .. %u", v->name, values[k], v->nvalues - 1);
        }
    }
    return 0;
}

int ga_observe(struct ga *ga, const double *values, double score, int failed, char *err,
               size_t errlen)
{
    int rc;
    if (ga->started)
        return ga_error(err, errlen, GA_ESTATE, "observations can be told only before the "
                        "first ask");
    if ((rc = check_values(ga, values, err, errlen)) < 0)
        return rc;
    if (!failed && !isfinite(score))
        return ga_error(err, errlen, GA_EINVAL, "observation: score %g is not finite", score);
    if (ga_history_find(ga, values) != SIZE_MAX)
        return 0; /* the first observation of a parameter set stands */
    rc = ga_history_add(ga, values, score, failed, 0, 1, NULL);
    if (rc < 0)
        return ga_error(err, errlen, rc, "out of memory");
    ga->observed++;
    return 0;
}

int ga_seed_design(struct ga *ga, const double *values, char *err, size_t errlen)
{
    if (ga->started)
        return ga_error(err, errlen, GA_ESTATE, "designs can be seeded only before the first ask");
    if (ga->nseeds == ga->cfg.initial_population)
        return ga_error(err, errlen, GA_ESTATE, "already %zu seeded designs, the initial "
                        "population size", ga->nseeds);
    int rc = check_values(ga, values, err, errlen);
    if (rc < 0)
        return rc;
    memcpy(&ga->seeds[ga->nseeds * ga->nvars], values, ga->nvars * sizeof *values);
    ga->nseeds++;
    return 0;
}

int ga_ask(struct ga *ga, const struct ga_candidate **cands, size_t *n)
{
    /* A first generation made only of observed values (history clones) has nothing to tell:
     * it is complete once the caller has seen it, so the next ask breeds on, as a bred
     * generation of clones is completed at once. */
    *cands = ga->cand;
    *n = 0;
    if (ga_breed_due(ga)) {
        if (ga->defer_breeding)
            return GA_ESTATE; /* the caller runs ga_breed_next first */
        ga_breed_next(ga);
    }
    ga->fresh = 0;
    *n = ga->stop == GA_RUNNING ? ga->gen.n : 0;
    return 0;
}

/* 64 lowercase hex digits into 32 bytes; -1 when it is not that. */
static int parse_sha256(const char *hex, uint8_t *out)
{
    for (size_t i = 0; i < 64; i++) {
        char ch = hex[i];
        int d = ch >= '0' && ch <= '9' ? ch - '0' : ch >= 'a' && ch <= 'f' ? ch - 'a' + 10 : -1;
        if (d < 0)
            return -1;
        if (i % 2 == 0)
            out[i / 2] = (uint8_t)(d << 4);
        else
            out[i / 2] |= (uint8_t)d;
    }
    return hex[64] == '\0' ? 0 : -1;
}

int ga_tell(struct ga *ga, size_t index, double score, int failed, int external,
            char *err, size_t errlen)
{
    return ga_tell_mesh(ga, index, score, failed, external, NULL, err, errlen);
}

int ga_tell_mesh(struct ga *ga, size_t index, double score, int failed, int external,
                 const char *mesh_sha256, char *err, size_t errlen)
{
    struct ga_candidate *c;
    uint8_t mesh[32];
    int rc;

    if (!ga->started || ga->stop != GA_RUNNING)
        return ga_error(err, errlen, GA_ESTATE, ga->started ? "the GA has stopped"
                        : "nothing was asked yet");
    if (index >= ga->gen.n)
        return ga_error(err, errlen, GA_EINVAL, "candidate %zu of %zu does not exist",
                        index, ga->gen.n);
    c = &ga->cand[index];
    if (c->clone != GA_CLONE_NONE)
        return ga_error(err, errlen, GA_ESTATE, "candidate %zu is a clone; its score is %s",
                        index, c->clone == GA_CLONE_HISTORY ? "known" : "its original's");
    if (c->told)
        return ga_error(err, errlen, GA_ESTATE, "candidate %zu was already told", index);
    if (!failed && !isfinite(score))
        return ga_error(err, errlen, GA_EINVAL, "candidate %zu: score %g is not finite",
                        index, score);

    if (mesh_sha256 && parse_sha256(mesh_sha256, mesh) < 0)
        return ga_error(err, errlen, GA_EINVAL, "candidate %zu: mesh sha256 \"%.80s\" is not "
                        "64 lowercase hex digits", index, mesh_sha256);

    rc = ga_history_add(ga, c->values, score, failed, external, 0,
                        mesh_sha256 && !failed ? mesh : NULL);
    if (rc < 0)
        return ga_error(err, errlen, rc, "out of memory");
    if (external)
        ga->external++;
    else
        ga->meshes++;
    for (size_t i = index; i < ga->gen.n; i++) {
        struct ga_candidate *s = &ga->cand[i];
        if (i == index || (s->clone == GA_CLONE_SIBLING && s->clone_of == index)) {
            s->told = 1;
            s->failed = failed != 0;
            s->score = failed ? 0 : score;
            ga->untold--;
        }
    }
    ga->fresh = 0;
    if (ga->untold == 0 && !ga->defer_breeding)
        complete_generation(ga);
    return 0;
}

/* ---- breeding elsewhere ---- */

void ga_defer_breeding(struct ga *ga, int on)
{
    ga->defer_breeding = on != 0;
}

/* The state in which the inline ga_ask builds (not started) or completes a generation (every
 * candidate known), less a generation ga_breed_next built that nobody has seen yet. */
int ga_breed_due(const struct ga *ga)
{
    if (!ga->started)
        return 1;
    return ga->stop == GA_RUNNING && ga->gen.n > 0 && ga->untold == 0 && !ga->fresh;
}

int ga_breed_next(struct ga *ga)
{
    if (!ga_breed_due(ga))
        return GA_ESTATE;
    if (!ga->started)
        ga_build_initial(ga);
    else
        complete_generation(ga);
    ga->fresh = 1;
    return 0;
}

enum ga_stop ga_done(const struct ga *ga)
{
    return ga->stop;
}

int ga_best(const struct ga *ga, double *values, double *score)
{
    if (ga->best == SIZE_MAX)
        return GA_ENOENT;
    if (values)
        memcpy(values, &ga->hvalues[ga->best * ga->nvars], ga->nvars * sizeof *values);
    if (score)
        *score = ga->hscore[ga->best];
    return 0;
}

void ga_stats(const struct ga *ga, struct ga_stats *out)
{
    out->generation = ga->generation;
    out->meshes = ga->meshes;
    out->external = ga->external;
    out->clones = ga->clones;
    out->failures = ga->failures;
    out->history = ga->nhist - ga->priors;
    out->observed = ga->observed;
}
