/* ga/breed.c: how a generation is built: the first generation (seeds, a Latin hypercube, the
 * pairwise cover of the categorical values), the paper's breeding (selection, crossover,
 * mutation, one clone retry) and model-guided breeding (a candidate pool ranked by the
 * Gaussian process of ga/gp.c or the Parzen density ratio of ga/model.c, ga/README.md). The
 * loop that asks for generations and ends them is ga/ga.c. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "codec.h"
#include "ga_int.h"
#include "gp.h"
#include "model.h"
#include "ops.h"

void ga_link_candidates(struct ga *ga)
{
    ga->untold = 0;
    for (size_t i = 0; i < ga->gen.n; i++) {
        ga->cand[i].values = &ga->gen.values[i * ga->nvars];
        if (!ga->cand[i].told)
            ga->untold++;
    }
}

/* Stop rule "max_iterations" taken literally: a generation never holds more candidates to
 * mesh than the budget has left. Clones cost nothing and are kept up to the cut; everything
 * after the last affordable candidate is dropped. Counted at breeding time, when every
 * earlier candidate is told, so the cut is the same on a resumed run. Tells marked external
 * do not count, so such a run may end below the budget, never above it. */
static void cut_to_budget(struct ga *ga)
{
    size_t left, fresh = 0;
    if (!ga->cfg.max_iterations)
        return;
    left = ga->cfg.max_iterations > ga->meshes ? ga->cfg.max_iterations - ga->meshes : 0;
    for (size_t i = 0; i < ga->gen.n; i++) {
        if (ga->cand[i].clone != GA_CLONE_NONE)
            continue;
        if (fresh == left) {
            ga->gen.n = i;
            return;
        }
        fresh++;
    }
}

void ga_mark_clones(struct ga *ga)
{
    for (size_t i = 0; i < ga->gen.n; i++) {
        struct ga_candidate *c = &ga->cand[i];
        const double *v = &ga->gen.values[i * ga->nvars];
        size_t h = ga_history_find(ga, v);

        c->clone = GA_CLONE_NONE;
        c->clone_of = 0;
        c->told = 0;
        c->failed = 0;
        c->score = 0;
        if (h != SIZE_MAX) {
            /* paper: "reverse lookup ... it just uses the fitness value from the history" */
            c->clone = GA_CLONE_HISTORY;
            c->told = 1;
            c->failed = ga->hfailed[h];
            c->score = ga->hscore[h];
            continue;
        }
        for (size_t j = 0; j < i; j++) {
            if (ga->cand[j].clone == GA_CLONE_NONE &&
                ga_history_same(&ga->gen.values[j * ga->nvars], v, ga->nvars)) {
                c->clone = GA_CLONE_SIBLING;
                c->clone_of = j;
                break;
            }
        }
    }
    cut_to_budget(ga);
    /* Only what survived the cut is a clone of this run, and an observation repeated by a
     * candidate becomes this job's own result. */
    for (size_t i = 0; i < ga->gen.n; i++) {
        if (ga->cand[i].clone == GA_CLONE_NONE)
            continue;
        ga->clones++;
        if (ga->cand[i].clone == GA_CLONE_HISTORY)
            ga_history_adopt(ga, ga_history_find(ga, &ga->gen.values[i * ga->nvars]));
    }
    ga_link_candidates(ga);
}

static void put_child(struct ga *ga, const uint8_t *genes)
{
    size_t i = ga->gen.n++;
    memcpy(&ga->gen.genes[i * ga->nbits], genes, ga->nbits);
    ga_codec_decode_all(&ga->space, genes, &ga->gen.values[i * ga->nvars]);
    memset(&ga->cand[i], 0, sizeof ga->cand[i]);
}

/* Beyond the paper: overwrites the genes of individuals first .. first+m-1 with a Latin
 * hypercube over the gene values. Each gene's range [0, 2^bits) is cut into m equal strata,
 * one draw per stratum, and the strata are shuffled across individuals per variable, so m
 * random individuals cover every part of every variable's range (and every categorical
 * value about equally) instead of clumping as independent draws do. */
static void stratify(struct ga *ga, size_t first, size_t m)
{
    size_t offset = 0;
    size_t *perm = ga->order; /* m <= poolcap; order is free between generations */
    for (size_t k = 0; k < ga->nvars; k++) {
        unsigned bits = ga->vars[k].bits;
        uint64_t levels = (uint64_t)1 << bits;
        for (size_t i = 0; i < m; i++)
            perm[i] = i;
        for (size_t i = m - 1; i > 0; i--) {
            size_t j = (size_t)ga_rng_below(&ga->rng, i + 1);
            size_t t = perm[i];
            perm[i] = perm[j];
            perm[j] = t;
        }
        for (size_t i = 0; i < m; i++) {
            /* stratum perm[i] is [perm[i] * L / m, (perm[i] + 1) * L / m) */
            uint64_t lo = (uint64_t)perm[i] * levels / m;
            uint64_t hi = ((uint64_t)perm[i] + 1) * levels / m;
            uint64_t gene = hi > lo ? lo + ga_rng_below(&ga->rng, hi - lo) : lo;
            ga_codec_set(&ga->gen.genes[(first + i) * ga->nbits], offset, bits, (uint32_t)gene);
        }
        offset += bits;
    }
    for (size_t i = first; i < first + m; i++)
        ga_codec_decode_all(&ga->space, &ga->gen.genes[i * ga->nbits],
                            &ga->gen.values[i * ga->nvars]);
}


static int discrete(const struct ga_var *v)
{
    return v->type == GA_CATEGORICAL || v->type == GA_BOOL;
}

/* Beyond the paper, for guided runs: rewrites the categorical and bool genes of individuals
 * first .. first+m-1 so that generation 1 covers as many pairs of values of two such
 * variables as it can (a greedy pairwise design in the manner of AETG, Cohen et al., "The
 * AETG System", 1997). Row by row and variable by variable, a value is chosen that completes
 * the most pairs not yet seen with the values already in the row, then the one used least,
 * then at random. Rows before `first` (the seeded designs) count as seen. On meshes every
 * combination of algorithm and recombination is its own basin, and a stratified draw of 10
 * left some of them untried in most runs. Reals and integers keep their Latin hypercube. */
static void cover_pairs(struct ga *ga, size_t first, size_t m)
{
    size_t nvars = ga->nvars, *off = calloc(nvars * nvars, sizeof *off), total = 0;
    size_t *used = NULL;
    uint8_t *seen = NULL;
    unsigned *vals = NULL;
    size_t *boff = calloc(nvars, sizeof *boff), bits = 0, ncount = 0;

    if (!off || !boff)
        goto out;
    for (size_t k = 0; k < nvars; k++) {
        boff[k] = bits;
        bits += ga->vars[k].bits;
        for (size_t j = 0; j < k; j++)
            if (discrete(&ga->vars[k]) && discrete(&ga->vars[j])) {
                off[j * nvars + k] = total;
                total += (size_t)ga->vars[j].nvalues * ga->vars[k].nvalues;
            }
        if (discrete(&ga->vars[k]))
            ncount += ga->vars[k].nvalues;
    }
    seen = calloc(total ? total : 1, 1);
    used = calloc(ncount ? ncount : 1, sizeof *used);
    vals = calloc(nvars, sizeof *vals);
    if (!seen || !used || !vals)
        goto out;
#define PAIR(j, k, a, b) seen[off[(j) * nvars + (k)] + (size_t)(a) * ga->vars[k].nvalues + (b)]
    for (size_t i = 0; i < first + m; i++) {
        double *v = &ga->gen.values[i * nvars];
        size_t uoff = 0; /* where var k's use counts start in used[] */
        for (size_t k = 0; k < nvars; k++) {
            const struct ga_var *var = &ga->vars[k];
            if (!discrete(var))
                continue;
            if (i >= first) {
                unsigned best = 0;
                size_t bnew = 0, bused = 0, nties = 0;
                for (unsigned x = 0; x < var->nvalues; x++) {
                    size_t fresh = 0;
                    for (size_t j = 0; j < k; j++)
                        if (discrete(&ga->vars[j]))
                            fresh += !PAIR(j, k, vals[j], x);
                    size_t u = used[uoff + x];
                    if (x == 0 || fresh > bnew || (fresh == bnew && u < bused)) {
                        best = x, bnew = fresh, bused = u, nties = 1;
                    } else if (fresh == bnew && u == bused &&
                               ga_rng_below(&ga->rng, ++nties) == 0) {
                        best = x; /* reservoir choice among the ties */
                    }
                }
                /* the gene band of value `best`: floor(gene * n / 2^bits) == best */
                uint64_t levels = (uint64_t)1 << var->bits;
                uint64_t gene = ((uint64_t)best * levels + var->nvalues - 1) / var->nvalues;
                ga_codec_set(&ga->gen.genes[i * ga->nbits], boff[k], var->bits, (uint32_t)gene);
                v[k] = ga_codec_decode(var, (uint32_t)gene);
            }
            vals[k] = (unsigned)v[k];
            used[uoff + vals[k]]++;
            uoff += var->nvalues;
            for (size_t j = 0; j < k; j++)
                if (discrete(&ga->vars[j]))
                    PAIR(j, k, vals[j], vals[k]) = 1;
        }
    }
#undef PAIR
out:
    free(off);
    free(boff);
    free(seen);
    free(used);
    free(vals);
}

static int guided_fill(struct ga *ga, size_t want, int from_parents);

void ga_build_initial(struct ga *ga)
{
    uint8_t *genes;
    ga->gen.n = 0;
    for (size_t s = 0; s < ga->nseeds; s++) {
        size_t i = ga->gen.n++;
        const double *v = &ga->seeds[s * ga->nvars];
        size_t offset = 0;
        genes = &ga->gen.genes[i * ga->nbits];
        for (size_t k = 0; k < ga->nvars; k++) {
            uint32_t gene = 0;
            (void)ga_codec_encode(&ga->vars[k], v[k], &gene); /* checked at seeding */
            ga_codec_set(genes, offset, ga->vars[k].bits, gene);
            offset += ga->vars[k].bits;
        }
        memcpy(&ga->gen.values[i * ga->nvars], v, ga->nvars * sizeof *v);
        memset(&ga->cand[i], 0, sizeof ga->cand[i]);
        ga->cand[i].seeded = 1;
    }
    size_t first = ga->gen.n, m = ga->cfg.initial_population - first;
    /* Observations from other jobs (ga_observe) are what the model learns from before this
     * job has meshed anything; without any success among them generation 1 is random. */
    if (ga->cfg.guided && m > 0 && ga->priors > 0 && guided_fill(ga, m, 0) == 0)
        m = 0;
    else
        ga->gen.n = first;
    while (ga->gen.n < ga->cfg.initial_population) {
        genes = &ga->gen.genes[ga->gen.n * ga->nbits]; /* scratch in place: put_child copies */
        for (size_t b = 0; b < ga->nbits; b++)
            genes[b] = (uint8_t)(ga_rng_next(&ga->rng) >> 63);
        put_child(ga, genes);
    }
    if (ga->cfg.stratified && m > 1)
        stratify(ga, first, m);
    if (ga->cfg.guided && ga->cfg.stratified && m > 1)
        cover_pairs(ga, first, m);
    ga->nseeds = 0;
    ga->generation = 1;
    ga->started = 1;
    ga_mark_clones(ga);
}

static size_t select_parent(struct ga *ga, const double *fitness)
{
    const struct ga_group *p = &ga->parents;
    if (ga->cfg.selection == GA_TOURNAMENT)
        return ga_ops_tournament(p->score, p->failed, p->n, ga->cfg.tournament_size,
                                 &ga->rng);
    return ga_ops_roulette(fitness, p->n, &ga->rng);
}

/* Whether values are in the history or already in the generation being built. */
static int known_here(const struct ga *ga, const double *v)
{
    if (ga_history_find(ga, v) != SIZE_MAX)
        return 1;
    for (size_t i = 0; i < ga->gen.n; i++)
        if (ga_history_same(&ga->gen.values[i * ga->nvars], v, ga->nvars))
            return 1;
    return 0;
}

/* Beyond the paper: a child that repeats a parameter set already evaluated, or already bred
 * in this generation, brings no information. With the fast and medium presets' pm = 0.001
 * most children are such clones once the parents agree, and the run spends its generations
 * on them (paper Table 2: "the algorithm will quickly settle on a local optimum"). Flipping
 * one random bit turns the clone into a neighbour of its parents instead: a local search
 * step exactly where the population has converged. After clone_retries flips it stays a
 * clone, as in the paper. */
static void avoid_clone(struct ga *ga, uint8_t *genes)
{
    double *v = ga->child_values;
    for (unsigned r = 0; r < ga->cfg.clone_retries; r++) {
        ga_codec_decode_all(&ga->space, genes, v);
        if (!known_here(ga, v))
            return;
        genes[ga_rng_below(&ga->rng, ga->nbits)] ^= 1;
    }
}

/* Two selected parents into c1 and c2: crossed over at one point with probability pc, else
 * copied. Mutation is left to the caller, whose order of random draws it decides. */
static void cross_parents(struct ga *ga, const double *fitness, uint8_t *c1, uint8_t *c2)
{
    const struct ga_group *p = &ga->parents;
    size_t nbits = ga->nbits;
    const uint8_t *a = &p->genes[select_parent(ga, fitness) * nbits];
    const uint8_t *b = &p->genes[select_parent(ga, fitness) * nbits];
    if (nbits > 1 && ga_rng_uniform(&ga->rng) < ga->cfg.crossover) {
        size_t point = 1 + (size_t)ga_rng_below(&ga->rng, nbits - 1);
        ga_ops_crossover(a, b, nbits, point, c1, c2);
    } else {
        memcpy(c1, a, nbits);
        memcpy(c2, b, nbits);
    }
}

/* Breeds two children of selected parents into c1 and c2: crossover with probability pc at
 * one point, then every bit flipped with probability pm. */
static void breed_pair(struct ga *ga, const double *fitness, uint8_t *c1, uint8_t *c2)
{
    cross_parents(ga, fitness, c1, c2);
    ga_ops_mutate(c1, ga->nbits, ga->cfg.mutation, &ga->rng);
    ga_ops_mutate(c2, ga->nbits, ga->cfg.mutation, &ga->rng);
}

/* Breeds `population` children from the parents: pairs chosen by selection, crossed over
 * with probability pc at one point, every bit then flipped with probability pm. Not written
 * with breed_pair (only its crossover is shared): the first child's clone retries draw before
 * the second child's mutation, and that order is the random sequence runs of the paper presets
 * have always had. */
static void breed_paper(struct ga *ga)
{
    const struct ga_group *p = &ga->parents;
    size_t nbits = ga->nbits;
    uint8_t *c1 = ga->children, *c2 = ga->children + nbits;
    double *fitness = ga->scratch;

    if (ga->cfg.selection == GA_ROULETTE)
        ga_ops_fitness(p->score, p->failed, p->n, fitness);
    while (ga->gen.n < ga->cfg.population) {
        cross_parents(ga, fitness, c1, c2);
        ga_ops_mutate(c1, nbits, ga->cfg.mutation, &ga->rng);
        avoid_clone(ga, c1);
        put_child(ga, c1);
        if (ga->gen.n < ga->cfg.population) {
            ga_ops_mutate(c2, nbits, ga->cfg.mutation, &ga->rng);
            avoid_clone(ga, c2);
            put_child(ga, c2);
        }
    }
}

/* The chromosome nearest to decoded values (each value encoded on its gene's grid). */
static void encode_values(const struct ga *ga, const double *values, uint8_t *genes)
{
    size_t offset = 0;
    for (size_t k = 0; k < ga->nvars; k++) {
        uint32_t gene = 0;
        (void)ga_codec_encode(&ga->vars[k], values[k], &gene); /* sampled inside the domain */
        ga_codec_set(genes, offset, ga->vars[k].bits, gene);
        offset += ga->vars[k].bits;
    }
}

/* A neighbour of design `from` (decoded), written as a chromosome into g: one variable
 * changed, or two with probability 1/2. A categorical or bool takes another value, a real or
 * integer moves by a Gaussian step of 0.1 of its range (an integer by at least 1). The local
 * move of a pattern search around the incumbent, on the gene grid. */
static void neighbour(struct ga *ga, const double *from, uint8_t *g, double *values)
{
    size_t nvars = ga->nvars, nchange = 1 + (size_t)ga_rng_below(&ga->rng, 2);
    memcpy(values, from, nvars * sizeof *values);
    for (size_t c = 0; c < nchange; c++) {
        size_t k = (size_t)ga_rng_below(&ga->rng, nvars);
        const struct ga_var *v = &ga->vars[k];
        if (discrete(v)) {
            if (v->nvalues > 1) {
                double other = (double)ga_rng_below(&ga->rng, v->nvalues - 1);
                values[k] = other >= values[k] ? other + 1 : other;
            }
            continue;
        }
        double span = v->max - v->min, step = 0.1 * span * ga_rng_normal(&ga->rng);
        double x = values[k] + step;
        if (v->type == GA_INT) {
            x = round(x);
            if (x == values[k] && span > 0)
                x += step < 0 ? -1 : 1;
        }
        if (x < v->min)
            x = v->min + (v->min - x < span ? v->min - x : 0);
        if (x > v->max)
            x = v->max - (x - v->max < span ? x - v->max : 0);
        values[k] = x < v->min ? v->min : x > v->max ? v->max : x;
    }
    encode_values(ga, values, g);
    ga_codec_decode_all(&ga->space, g, values);
}

/* The climbed acquisition (cfg.acquisition GA_ACQUISITION_CLIMB, ga/README.md): the steps of
 * a real or integer, in fractions of its range (an integer moves by at least 1), and at most
 * CLIMB_ROUNDS moves per pick. */
static const double climb_steps[] = {0.02, 0.05, 0.12, 0.3};
#define CLIMB_ROUNDS 10

/* The rank of a design by the GP's lower confidence bound with weight kappa, higher is
 * better: ga_gp_rank's with GA_GP_KAPPA. */
static double lcb_rank(struct ga_gp *gp, const double *v, double kappa)
{
    double mean, sd;
    if (kappa == GA_GP_KAPPA)
        return ga_gp_rank(gp, v);
    ga_gp_predict(gp, v, &mean, &sd);
    return -(mean - kappa * sd);
}

/* The inert-clone prediction (cfg.inert): pairs of this run's evaluations that gave the same
 * mesh and differ only in categoricals and bools, each as the history index of its first and
 * which variables differ (nvars bytes per pair). */
struct inert {
    size_t *first;
    uint8_t *mask;
    size_t n;
};

static int inert_clone(const struct ga *ga, const double *v, const struct inert *in);

/* Where a climb may go (climb): the bound's weight, and optionally a box around a center
 * for the reals and integers (half-widths in fractions of each range, an integer at least
 * 1), and whether the first round must move even when no move raises the rank (a climb
 * that starts from an evaluated design). */
struct climb_limits {
    double kappa;
    const double *center, *box; /* NULL: no box */
    int force;
    const struct inert *inert;  /* designs predicted to repeat a mesh are skipped; or NULL */
};

static int in_box(const struct ga *ga, const struct climb_limits *lim, const double *w)
{
    for (size_t k = 0; lim->center && k < ga->nvars; k++) {
        const struct ga_var *var = &ga->vars[k];
        if (discrete(var))
            continue;
        double half = lim->box[k] * (var->max - var->min);
        if (var->type == GA_INT && half < 1)
            half = 1;
        if (fabs(w[k] - lim->center[k]) > half * (1 + 1e-9))
            return 0;
    }
    return 1;
}

/* A local search of the GP's rank (a lower confidence bound) from design v (decoded, on
 * the gene grid), in place, with its chromosome in g: each round tries every move of one
 * variable (a real or integer up or down by each of climb_steps, a categorical or bool to
 * each other value), on the gene grid, skipping designs already evaluated or picked and
 * those outside the limits' box, and takes the move that raises the rank most; it stops
 * when none does. No random draws: a function of the fit and the history. `w` is scratch
 * for 2 * nvars values. Returns whether v moved. Standard Bayesian optimization maximizes
 * its acquisition rather than ranking a fixed sample (SMAC's local search from the best
 * candidates, Hutter et al. 2011); in a space of a few mixed dimensions a pool of 100 is
 * sparse. */
static int climb(struct ga *ga, struct ga_gp *gp, double *v, uint8_t *g, double *w,
                 const struct climb_limits *lim)
{
    size_t nvars = ga->nvars, nsteps = sizeof climb_steps / sizeof climb_steps[0];
    double *bw = w + nvars, cur = lcb_rank(gp, v, lim->kappa);
    int any = 0;
    for (int r = 0; r < CLIMB_ROUNDS; r++) {
        double bestr = cur;
        int moved = 0;
        for (size_t k = 0; k < nvars; k++) {
            const struct ga_var *var = &ga->vars[k];
            size_t nm = discrete(var) ? var->nvalues : 2 * nsteps;
            for (size_t m = 0; m < nm; m++) {
                memcpy(w, v, nvars * sizeof *w);
                if (discrete(var)) {
                    if ((double)m == v[k])
                        continue;
                    w[k] = (double)m;
                } else {
                    double span = var->max - var->min;
                    double x = v[k] + (m & 1 ? -1 : 1) * climb_steps[m / 2] * span;
                    if (var->type == GA_INT) {
                        x = round(x);
                        if (x == v[k])
                            x += m & 1 ? -1 : 1;
                    }
                    w[k] = x < var->min ? var->min : x > var->max ? var->max : x;
                }
                encode_values(ga, w, g);
                ga_codec_decode_all(&ga->space, g, w);
                if (ga_history_same(w, v, nvars) || known_here(ga, w) || !in_box(ga, lim, w) ||
                    (lim->inert && inert_clone(ga, w, lim->inert)))
                    continue;
                double rk = lcb_rank(gp, w, lim->kappa);
                /* strict: ties keep the earlier move; a forced first round takes its best */
                if (rk > bestr || (r == 0 && lim->force && !moved)) {
                    bestr = rk;
                    memcpy(bw, w, nvars * sizeof *bw);
                    moved = 1;
                }
            }
        }
        if (!moved)
            break;
        any = 1;
        cur = bestr;
        memcpy(v, bw, nvars * sizeof *v);
    }
    encode_values(ga, v, g);
    return any;
}

/* The endgame (cfg.endgame, ga/README.md): the weight of the uncertainty in its climbs, the
 * box around each center (a share of each range) and how many basins it refines. */
#define ENDGAME_KAPPA 1.0
#define ENDGAME_BOX 0.15
#define ENDGAME_CENTERS 3

/* Whether this generation is bred in the endgame: the last cfg.endgame share of a budget. */
static int in_endgame(const struct ga *ga)
{
    return ga->cfg.endgame > 0 && ga->cfg.max_iterations &&
           (double)ga->meshes >= (1.0 - ga->cfg.endgame) * (double)ga->cfg.max_iterations;
}

/* Whether history entries a and b gave the very same mesh (both with a mesh hash). */
static int same_mesh(const struct ga *ga, size_t a, size_t b)
{
    return ga->hhasmesh[a] && ga->hhasmesh[b] &&
           !memcmp(&ga->hmesh[a * 32], &ga->hmesh[b * 32], 32);
}

/* Whether designs a and b have the same categorical and bool values: the same basin. */
static int same_basin(const struct ga *ga, const double *a, const double *b)
{
    for (size_t k = 0; k < ga->nvars; k++)
        if (discrete(&ga->vars[k]) && a[k] != b[k])
            return 0;
    return 1;
}

/* Up to k history indices of this job's best successful evaluations, lowest score first
 * (the earliest on a tie, so out[0] is the incumbent), each the best of its basin and no two
 * of the same mesh. */
static size_t best_distinct(const struct ga *ga, size_t *out, size_t k)
{
    size_t n = 0;
    while (n < k) {
        size_t b = SIZE_MAX;
        for (size_t h = 0; h < ga->nhist; h++) {
            const double *v = &ga->hvalues[h * ga->nvars];
            int skip = ga->hfailed[h] || ga->hprior[h];
            for (size_t i = 0; i < n && !skip; i++)
                skip = out[i] == h || same_mesh(ga, out[i], h) ||
                       same_basin(ga, &ga->hvalues[out[i] * ga->nvars], v);
            if (!skip && (b == SIZE_MAX || ga->hscore[h] < ga->hscore[b]))
                b = h;
        }
        if (b == SIZE_MAX)
            break;
        out[n++] = b;
    }
    return n;
}

/* At most this many basins (combinations of categorical and bool values) are enumerated by
 * the explore pick of cfg.explore GA_EXPLORE_BASINS; a larger space explores uniformly. */
#define EXPLORE_BASINS_MAX 4096

/* The explore pick among basins (cfg.explore GA_EXPLORE_BASINS, ga/README.md): every
 * combination of categorical and bool values that no evaluation of this run (nor a candidate
 * of this generation) has, at the incumbent's reals and integers, ranked by the GP's bound;
 * the best into v and g. Returns 0 when every combination was tried or there are too many. */
static int untried_basin(struct ga *ga, struct ga_gp *gp, const double *inc, double *v,
                         uint8_t *g, double *w)
{
    size_t nvars = ga->nvars, ncomb = 1;
    for (size_t k = 0; k < nvars; k++) {
        if (!discrete(&ga->vars[k]))
            continue;
        ncomb *= ga->vars[k].type == GA_BOOL ? 2 : ga->vars[k].nvalues;
        if (ncomb > EXPLORE_BASINS_MAX)
            return 0;
    }
    double bestr = 0;
    int found = 0;
    for (size_t c = 0; c < ncomb; c++) {
        size_t rest = c;
        memcpy(w, inc, nvars * sizeof *w);
        for (size_t k = 0; k < nvars; k++) {
            if (!discrete(&ga->vars[k]))
                continue;
            size_t nv = ga->vars[k].type == GA_BOOL ? 2 : ga->vars[k].nvalues;
            w[k] = (double)(rest % nv);
            rest /= nv;
        }
        int tried = 0;
        for (size_t h = 0; h < ga->nhist && !tried; h++)
            tried = !ga->hprior[h] && same_basin(ga, &ga->hvalues[h * nvars], w);
        for (size_t i = 0; i < ga->gen.n && !tried; i++)
            tried = same_basin(ga, &ga->gen.values[i * nvars], w);
        if (tried)
            continue;
        encode_values(ga, w, g);
        ga_codec_decode_all(&ga->space, g, w);
        if (known_here(ga, w))
            continue;
        double rk = ga_gp_rank(gp, w);
        if (!found || rk > bestr) {
            bestr = rk;
            memcpy(v, w, nvars * sizeof *v);
            found = 1;
        }
    }
    if (found)
        encode_values(ga, v, g);
    return found;
}

/* A pick made outside the pool (the basins' explore pick, the endgame), decoded v with
 * chromosome g: the generation's next candidate, the pool's candidates equal to it taken, and
 * believed by the GP. */
static void pick_spare(struct ga *ga, struct ga_gp *gp, const uint8_t *g, const double *v,
                       const double *values, uint8_t *taken, size_t npool)
{
    put_child(ga, g);
    for (size_t j = 0; j < npool; j++)
        if (!taken[j] && ga_history_same(&values[j * ga->nvars], v, ga->nvars))
            taken[j] = 1;
    ga_gp_believe(gp, v);
}

/* The roles of a pool's candidates (guided_fill). */
enum pool_role {
    ROLE_BRED,    /* a child of the parents as the paper breeds it */
    ROLE_JOINT,   /* a draw from the good evaluations' joint density */
    ROLE_UNIFORM, /* a uniform random chromosome */
    ROLE_MIX,     /* every variable from a different good evaluation's kernel */
    ROLE_SWEEP,   /* the incumbent with one categorical or bool changed */
    ROLE_LOCAL    /* a random neighbour of the incumbent */
};

/* The role of pool slot j: in turn a bred pair (2 slots), a joint draw, a uniform design, a
 * mixed draw and a neighbour of the incumbent. Without parents (generation 1) the bred pair
 * is uniform too. */
static enum pool_role slot_role(size_t j, int from_parents)
{
    static const enum pool_role cycle[] = {ROLE_BRED, ROLE_BRED, ROLE_JOINT, ROLE_UNIFORM,
                                           ROLE_MIX, ROLE_LOCAL};
    enum pool_role r = cycle[j % (sizeof cycle / sizeof cycle[0])];
    return r == ROLE_BRED && !from_parents ? ROLE_UNIFORM : r;
}

/* Collects in (cfg.inert) the pairs of this run's evaluations that gave the same mesh and
 * differ only in categoricals and bools. Returns 0 or GA_ENOMEM. */
static int inert_pairs(const struct ga *ga, struct inert *in)
{
    size_t cap = 0, nvars = ga->nvars;
    for (size_t a = 0; a < ga->nhist; a++) {
        if (ga->hfailed[a] || !ga->hhasmesh[a])
            continue;
        for (size_t b = a + 1; b < ga->nhist; b++) {
            if (ga->hfailed[b] || !same_mesh(ga, a, b))
                continue;
            const double *va = &ga->hvalues[a * nvars], *vb = &ga->hvalues[b * nvars];
            int only_discrete = 1;
            for (size_t k = 0; k < nvars && only_discrete; k++)
                only_discrete = va[k] == vb[k] || discrete(&ga->vars[k]);
            if (!only_discrete)
                continue;
            if (in->n == cap) {
                size_t ncap = cap ? 2 * cap : 8;
                size_t *f = realloc(in->first, ncap * sizeof *f);
                if (!f)
                    return GA_ENOMEM;
                in->first = f;
                uint8_t *m = realloc(in->mask, ncap * nvars);
                if (!m)
                    return GA_ENOMEM;
                in->mask = m;
                cap = ncap;
            }
            in->first[in->n] = a;
            for (size_t k = 0; k < nvars; k++)
                in->mask[in->n * nvars + k] = va[k] != vb[k];
            in->n++;
        }
    }
    return 0;
}

/* Whether design v is predicted to repeat a mesh already made (cfg.inert): for one of the
 * pairs, v has the pair's categoricals and bools wherever the two agree, and differs from
 * one of this run's evaluations, or a candidate of the generation being built, only in
 * variables on which the pair differs. */
static int inert_clone(const struct ga *ga, const double *v, const struct inert *in)
{
    size_t nvars = ga->nvars;
    for (size_t p = 0; p < in->n; p++) {
        const double *va = &ga->hvalues[in->first[p] * nvars];
        const uint8_t *m = &in->mask[p * nvars];
        int context = 1;
        for (size_t k = 0; k < nvars && context; k++)
            context = m[k] || !discrete(&ga->vars[k]) || v[k] == va[k];
        if (!context)
            continue;
        for (size_t h = 0; h < ga->nhist + ga->gen.n; h++) {
            int hist = h < ga->nhist;
            const double *vs = hist ? &ga->hvalues[h * nvars]
                                    : &ga->gen.values[(h - ga->nhist) * nvars];
            int near = !hist || !ga->hprior[h];
            for (size_t k = 0; k < nvars && near; k++)
                near = m[k] || vs[k] == v[k];
            if (near)
                return 1;
        }
    }
    return 0;
}

/* The global picks' box (cfg.global_box): the range of the reals and integers of the run's
 * GOOD_BOX_N best evaluations, widened by cfg.global_box of each range on both sides. */
#define GOOD_BOX_N 5

/* Moves design v (chromosome g) into the global picks' box, its reals and integers clipped to
 * it and put back on the gene grid, and writes the box into box[0 .. 2 * nvars) as centers,
 * then half-widths in fractions of each range (climb_limits). Returns 0 when the run has no
 * successful evaluation of its own yet (no box). */
static int good_box(const struct ga *ga, double *v, uint8_t *g, double *box)
{
    size_t nvars = ga->nvars, top[GOOD_BOX_N], nt = 0;
    for (; nt < GOOD_BOX_N; nt++) {
        size_t b = SIZE_MAX;
        for (size_t h = 0; h < ga->nhist; h++) {
            int used = ga->hfailed[h] || ga->hprior[h];
            for (size_t t = 0; t < nt && !used; t++)
                used = top[t] == h;
            if (!used && (b == SIZE_MAX || ga->hscore[h] < ga->hscore[b]))
                b = h; /* strict <: the earliest on a tie */
        }
        if (b == SIZE_MAX)
            break;
        top[nt] = b;
    }
    if (!nt)
        return 0;
    for (size_t k = 0; k < nvars; k++) {
        const struct ga_var *var = &ga->vars[k];
        double span = var->max - var->min, lo = INFINITY, hi = -INFINITY;
        for (size_t t = 0; t < nt; t++) {
            double x = ga->hvalues[top[t] * nvars + k];
            lo = x < lo ? x : lo;
            hi = x > hi ? x : hi;
        }
        lo -= ga->cfg.global_box * span;
        hi += ga->cfg.global_box * span;
        box[k] = (lo + hi) / 2;
        box[nvars + k] = span > 0 ? (hi - lo) / 2 / span : 0;
        if (!discrete(var) && v[k] < lo)
            v[k] = lo < var->min ? var->min : lo;
        if (!discrete(var) && v[k] > hi)
            v[k] = hi > var->max ? var->max : hi;
    }
    encode_values(ga, v, g);
    ga_codec_decode_all(&ga->space, g, v);
    return 1;
}

/* Beyond the paper: model-guided breeding (ga/README.md). Fills `want` more individuals of
 * the current generation out of a pool of about guided * want candidates of several roles
 * (slot_role), plus every design one categorical or bool away from the incumbent best. A
 * model fitted to the whole history (observations from ga_observe included, failures as
 * the worst) ranks the pool: the Gaussian process (cfg.surrogate GA_SURROGATE_GP, with two
 * successes or more) or the Parzen density ratio, which also draws the pool's model designs.
 * Each pick takes the best-ranked candidate not yet known among those its turn allows, then
 * counts it as evaluated (the GP's kriging believer, Parzen's constant liar) so the next pick
 * lands elsewhere:
 * - the last pick of a generation (of 2 or more) is among the uniform designs only while
 *   fewer than 2 * initial_population meshes were made, then local like the second;
 * - the second (of 3 or more) is local: a categorical sweep of the incumbent while one is
 *   left (with cfg.sweep GA_SWEEP_HOLD the one the GP's mean rates best, meshed at the
 *   incumbent's reals and integers, not climbed), else a neighbour of it;
 * - every other pick is among the whole pool.
 * With cfg.inert a candidate predicted to repeat a mesh of this run (inert_clone) is not
 * picked, nor climbed onto.
 * Returns 0, GA_ENOENT when no evaluation succeeded yet (nothing to learn from: the caller
 * breeds as the paper does) or GA_ENOMEM. Both are decided before any random draw, so the
 * run stays reproducible. */
static int guided_fill(struct ga *ga, size_t want, int from_parents)
{
    struct ga_model model;
    struct ga_gp gp;
    int use_gp = 0, climbing = 0;
    size_t nbred = (size_t)ga->cfg.guided * want, nbits = ga->nbits, nvars = ga->nvars;
    size_t nsweep = 0, npool;
    uint8_t *genes = NULL, *taken = NULL, *role = NULL;
    struct inert inert = {NULL, NULL, 0};
    double *values = NULL, *rank = NULL, *work = NULL, *fitness = ga->scratch;
    const double *inc = ga->best != SIZE_MAX ? &ga->hvalues[ga->best * nvars] : NULL;
    int rc;

    if (nbred < want)
        nbred = want;
    if (inc)
        for (size_t k = 0; k < nvars; k++)
            nsweep += discrete(&ga->vars[k]) ? ga->vars[k].nvalues - 1 : 0;
    npool = nbred + nsweep;
    rc = ga_model_fit(&model, ga->vars, nvars, ga->hvalues, ga->hscore, ga->hfailed, ga->hmesh,
                      ga->hhasmesh, ga->nhist, want);
    if (rc < 0)
        return rc;
    if (ga->cfg.surrogate == GA_SURROGATE_GP) {
        rc = ga_gp_fit(&gp, ga->vars, nvars, ga->hvalues, ga->hscore, ga->hfailed, ga->nhist,
                       want);
        if (rc == GA_ENOMEM)
            goto out;
        use_gp = rc == 0; /* fewer than two successes: the Parzen ranking */
        climbing = use_gp && ga->cfg.acquisition == GA_ACQUISITION_CLIMB;
    }
    rc = GA_ENOMEM;
    genes = malloc((npool + 1) * nbits);
    values = malloc((npool + 1) * nvars * sizeof *values);
    rank = malloc(npool * sizeof *rank);
    work = malloc(6 * nvars * sizeof *work); /* a climb's scratch, then three boxes */
    taken = calloc(npool, 1);
    role = calloc(npool + 1, 1);
    if (!genes || !values || !rank || !work || !taken || !role)
        goto out;
    if (ga->cfg.inert && inert_pairs(ga, &inert) < 0)
        goto out;
    const struct inert *predict = inert.n ? &inert : NULL;

    if (from_parents && ga->cfg.selection == GA_ROULETTE)
        ga_ops_fitness(ga->parents.score, ga->parents.failed, ga->parents.n, fitness);
    for (size_t j = 0; j < nbred; j++) {
        uint8_t *g = &genes[j * nbits];
        double *v = &values[j * nvars];
        enum pool_role r = slot_role(j, from_parents && ga->parents.n > 0);
        if (r == ROLE_LOCAL && !inc)
            r = ROLE_UNIFORM;
        role[j] = (uint8_t)r;
        switch (r) {
        case ROLE_BRED:
            /* the pair's second child lands in the next slot, or in the spare one at the end */
            breed_pair(ga, fitness, g, &genes[(j + 1) * nbits]);
            ga_codec_decode_all(&ga->space, g, v);
            if (j + 1 < nbred) {
                j++;
                role[j] = ROLE_BRED;
                ga_codec_decode_all(&ga->space, &genes[j * nbits], &values[j * nvars]);
            }
            break;
        case ROLE_JOINT:
        case ROLE_MIX:
            if (r == ROLE_JOINT)
                ga_model_sample(&model, &ga->rng, v);
            else
                ga_model_sample_mix(&model, &ga->rng, v);
            encode_values(ga, v, g);
            ga_codec_decode_all(&ga->space, g, v); /* onto the gene grid */
            break;
        case ROLE_LOCAL:
            neighbour(ga, inc, g, v);
            break;
        default:
            for (size_t b = 0; b < nbits; b++)
                g[b] = (uint8_t)(ga_rng_next(&ga->rng) >> 63);
            ga_codec_decode_all(&ga->space, g, v);
            break;
        }
    }
    /* The sweep: every other value of every categorical and bool of the incumbent. */
    for (size_t k = 0, j = nbred; inc && k < nvars; k++) {
        const struct ga_var *var = &ga->vars[k];
        if (!discrete(var))
            continue;
        for (unsigned x = 0; x < var->nvalues; x++) {
            if ((double)x == inc[k])
                continue;
            double *v = &values[j * nvars];
            memcpy(v, inc, nvars * sizeof *v);
            v[k] = x;
            encode_values(ga, v, &genes[j * nbits]);
            ga_codec_decode_all(&ga->space, &genes[j * nbits], v);
            role[j++] = ROLE_SWEEP;
        }
    }

    /* A candidate already evaluated, observed or in this generation is not worth a mesh. */
    for (size_t j = 0; j < npool; j++) {
        const double *v = &values[j * nvars];
        taken[j] = ga_history_find(ga, v) != SIZE_MAX;
        for (size_t i = 0; i < ga->gen.n && !taken[j]; i++)
            taken[j] = ga_history_same(&ga->gen.values[i * nvars], v, nvars);
        for (size_t i = 0; i < j && !taken[j]; i++)
            taken[j] = ga_history_same(&values[i * nvars], v, nvars);
        if (!taken[j] && predict)
            taken[j] = inert_clone(ga, v, predict);
    }
    int exploring = ga->meshes < 2 * ga->cfg.initial_population;
    int hold = climbing && ga->cfg.sweep == GA_SWEEP_HOLD;
    /* The endgame's centers, and the boxes of its climbs and of the trust region. */
    size_t centers[ENDGAME_CENTERS], ncenters = 0;
    double *endbox = work + 2 * nvars, *trustbox = work + 3 * nvars, *goodbox = work + 4 * nvars;
    if (climbing && inc && in_endgame(ga))
        ncenters = best_distinct(ga, centers, ENDGAME_CENTERS);
    for (size_t k = 0; climbing && k < nvars; k++) {
        endbox[k] = ENDGAME_BOX;
        trustbox[k] = gp.scale[k];
    }
    for (size_t picked = 0; picked < want; picked++) {
        size_t best = SIZE_MAX;
        if (ga->cfg.explore == GA_EXPLORE_BASINS && use_gp && inc && want >= 2 &&
            picked == want - 1 && exploring) {
            /* the explore pick in the basin the GP rates best of those not tried yet */
            double *v = &values[npool * nvars];
            uint8_t *g = &genes[npool * nbits];
            if (untried_basin(ga, &gp, inc, v, g, work)) {
                pick_spare(ga, &gp, g, v, values, taken, npool);
                continue;
            }
        }
        if (ncenters) {
            /* The endgame: even picks refine the incumbent, odd ones the best evaluations of
             * the next best basins in turn, each a forced climb from there kept near it. */
            size_t c = picked % 2 == 0 || ncenters == 1
                           ? centers[0]
                           : centers[1 + (picked / 2) % (ncenters - 1)];
            const double *cv = &ga->hvalues[c * nvars];
            double *v = &values[npool * nvars];
            uint8_t *g = &genes[npool * nbits];
            struct climb_limits lim = {ENDGAME_KAPPA, cv, endbox, 1, predict};
            memcpy(v, cv, nvars * sizeof *v);
            if (climb(ga, &gp, v, g, work, &lim) && !known_here(ga, v)) {
                pick_spare(ga, &gp, g, v, values, taken, npool);
                continue;
            }
            /* nothing new near it: the pick as before the endgame */
        }
        /* The last pick is taken among the uniform designs only: the model still chooses,
         * but away from where the good evaluations already are. Without it the picks clung
         * to the first basin found (one Gmsh algorithm, recombination off) and most seeds
         * never saw the better basins that random draws reach. The second is local: around
         * the incumbent, its categorical sweep first. Once twice generation 1's size has
         * been meshed the last pick is local too: exploitation grows as the budget is spent
         * (ga/README.md, "the exploitation schedule"). */
        int last = want >= 2 && picked == want - 1;
        int local_pick = inc && ((want >= 3 && picked == 1) || (last && !exploring));
        int explore_pick = last && !local_pick;
        int hold_pick = hold && local_pick;
        for (int pass = 0; pass < 3 && best == SIZE_MAX; pass++) {
            for (size_t j = 0; j < npool; j++) {
                if (taken[j])
                    continue;
                if (pass == 0 && explore_pick && role[j] != ROLE_UNIFORM)
                    continue;
                if (pass == 0 && local_pick && role[j] != ROLE_SWEEP)
                    continue;
                if (pass == 1 && !(local_pick && role[j] == ROLE_LOCAL))
                    continue;
                /* a held sweep compares basins at the incumbent's sizes by the mean */
                if (hold_pick && pass == 0)
                    rank[j] = lcb_rank(&gp, &values[j * nvars], 0);
                else
                    rank[j] = use_gp ? ga_gp_rank(&gp, &values[j * nvars])
                                     : ga_model_rank(&model, &values[j * nvars]);
                if (best == SIZE_MAX || rank[j] > rank[best])
                    best = j; /* strict >: ties keep the earlier candidate */
            }
        }
        if (best == SIZE_MAX) {
            /* Every candidate is known: fill up with the pool's first ones; they become
             * clones and cost nothing, as the paper's clones do. */
            best = picked % npool;
        }
        taken[best] = 1;
        /* The climbed acquisition: every pick but the explore one climbs the bound from the
         * candidate chosen, a global pick anywhere, a local one from its sweep or neighbour. */
        if (climbing && !explore_pick && !(hold && role[best] == ROLE_SWEEP) &&
            !known_here(ga, &values[best * nvars])) {
            /* with the trust region a local pick stays within a length scale of the best */
            struct climb_limits lim = {GA_GP_KAPPA, NULL, NULL, 0, predict};
            if (ga->cfg.trust_region && local_pick) {
                lim.center = inc;
                lim.box = trustbox;
            }
            if (ga->cfg.global_box > 0 && !local_pick && ga->nhist >= GOOD_BOX_N &&
                good_box(ga, &values[best * nvars], &genes[best * nbits], goodbox)) {
                lim.center = goodbox;
                lim.box = goodbox + nvars;
            }
            climb(ga, &gp, &values[best * nvars], &genes[best * nbits], work, &lim);
        }
        put_child(ga, &genes[best * nbits]);
        for (size_t j = 0; climbing && j < npool; j++) /* a climb may land on another one */
            if (!taken[j] && ga_history_same(&values[j * nvars], &values[best * nvars], nvars))
                taken[j] = 1;
        if (use_gp)
            ga_gp_believe(&gp, &values[best * nvars]);
        else
            ga_model_lie(&model, &values[best * nvars]);
    }
    rc = 0;
out:
    free(genes);
    free(values);
    free(rank);
    free(work);
    free(taken);
    free(role);
    free(inert.first);
    free(inert.mask);
    ga_model_free(&model);
    if (use_gp)
        ga_gp_free(&gp);
    return rc;
}

/* One later generation: guided when configured and the model has something to learn from,
 * else the paper's breeding. */
void ga_breed(struct ga *ga)
{
    ga->gen.n = 0;
    if (!ga->cfg.guided || guided_fill(ga, ga->cfg.population, 1) < 0) {
        ga->gen.n = 0; /* GA_ENOMEM may strike halfway */
        breed_paper(ga);
    }
    ga_mark_clones(ga);
}
