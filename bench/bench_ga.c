/* bench/bench_ga.c: does the GA beat uniform random search at the paper's budgets?
 * For every objective, every preset and every budget (50, 90, 400 meshes) it runs 10 seeds
 * and prints the median best score of the GA and of random search over the same space, and
 * their ratio (< 1: the GA is better, scores are lower-is-better).
 *
 * An objective is a design space plus an evaluation function; the noisy synthetic one is
 * built in, and the real gmsh objective plugs into `objectives[]` the same way once the
 * gmsh adapter exists. Usage: bench_ga [objective-name]; BENCH_SEEDS=200 for more seeds. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../ga/codec.h"
#include "../ga/ga.h"
#include "../ga/rng.h"

#define MAX_SEEDS 1000
static int nseeds = 10; /* BENCH_SEEDS overrides, e.g. to check a difference is not noise */
#define MAX_BUDGET 400

struct bench_objective {
    const char *name;
    const char *about;
    const struct ga_space *space;
    /* Returns 0 and sets *score, or non-zero when the evaluation failed (no mesh). */
    int (*eval)(void *ctx, const double *values, double *score);
    void *ctx;
};

/* ---- the noisy synthetic objective ----
 * Shaped like the paper's Fig. 4 interaction plots for a mesher: a mixed space (a size
 * factor, an angle, a smoothing count, two algorithm choices and a flag), a narrow good
 * region whose position depends on the categoricals, interactions between variables,
 * deterministic roughness (the same parameters always give the same score, as a mesher
 * does) and a failure region plus scattered failures. The minimum is close to 1.0. */

static const struct ga_var synthetic_vars[] = {
    {"size_factor", GA_REAL, 0.2, 2.0, 0, 0},
    {"min_angle", GA_REAL, 0, 45, 0, 0},
    {"smoothing", GA_INT, 0, 20, 0, 0},
    {"algorithm", GA_CATEGORICAL, 0, 0, 6, 0},
    {"recombination", GA_CATEGORICAL, 0, 0, 4, 0},
    {"subdivide", GA_BOOL, 0, 0, 0, 0},
};
static const struct ga_space synthetic_space = {synthetic_vars, 6};

static uint64_t mix(uint64_t h)
{
    h ^= h >> 33;
    h *= 0xff51afd7ed558ccdu;
    h ^= h >> 33;
    h *= 0xc4ceb9fe1a85ec53u;
    return h ^ (h >> 33);
}

/* A value in [0, 1) fixed by the parameters: the "noise" of re-meshing nearby parameters. */
static double roughness(const double *v, size_t n, uint64_t salt)
{
    uint64_t h = salt;
    for (size_t i = 0; i < n; i++) {
        uint64_t bits;
        double x = v[i];
        memcpy(&bits, &x, sizeof bits);
        h = mix(h ^ bits);
    }
    return (double)(h >> 11) * 0x1.0p-53;
}

static int synthetic_eval(void *ctx, const double *v, double *score)
{
    static const double algorithm_cost[6] = {1.6, 0.9, 0.0, 2.2, 0.7, 1.3};
    /* the best recombination depends on the algorithm */
    static const double recombination_cost[6][4] = {
        {0.0, 0.8, 1.5, 0.6}, {1.0, 0.0, 0.7, 1.4}, {1.2, 1.6, 0.0, 0.9},
        {0.5, 0.0, 1.1, 1.8}, {0.9, 1.3, 0.4, 0.0}, {0.0, 0.6, 1.0, 1.7},
    };
    double size = v[0], angle = v[1], smooth = v[2];
    int alg = (int)v[3], rec = (int)v[4], sub = (int)v[5];
    (void)ctx;

    /* failure region: a fast algorithm with a fine size and no smoothing gives up */
    if (alg == 3 && size < 0.5)
        return 1;
    if (roughness(v, 6, 7) < 0.03) /* scattered failures, 3 % */
        return 1;

    /* the best size moves with the algorithm: narrow valley in log(size) */
    double best_size = 0.45 + 0.12 * alg;
    double ls = log(size / best_size);
    double s = 1.0;
    s += 6.0 * ls * ls;
    /* angle interacts with size: the best angle grows with the size factor */
    double da = (angle - 18 * size) / 45;
    s += 3.0 * da * da;
    s += 0.06 * fabs(smooth - 12) + (sub ? 0.0 : 0.5) * (alg == 2 ? 1 : 0.4);
    s += algorithm_cost[alg] + recombination_cost[alg][rec];
    /* discontinuities: element count parity flips as the size crosses thresholds */
    s += 0.25 * (((int)floor(size * 10 + smooth * 0.3)) & 1);
    /* noise: +/- 0.2 fixed per parameter set */
    s += 0.4 * (roughness(v, 6, 11) - 0.5);
    *score = s;
    return 0;
}

static const struct bench_objective synthetic = {
    "synthetic",
    "noisy mixed-type synthetic function (minimum near 0.8 .. 1.0, ~3 % + region failures)",
    &synthetic_space,
    synthetic_eval,
    NULL,
};

/* The gmsh objective (issue 4: an airfoil-to-platform fillet) is added here once
 * adapters/gmsh provides an in-process evaluation. */
static const struct bench_objective *const objectives[] = {&synthetic};

/* ---- the two optimizers, each reporting the best score after every evaluation ---- */

/* best[k] = best successful score among the first k + 1 evaluations (INFINITY if none).
 * Returns the number of evaluations made (meshes). */
/* A GA setting under test: a preset, as shipped or with the beyond-the-paper options
 * forced off ("paper"). */
struct method {
    const char *label;
    const char *preset;
    int paper;
};

static size_t run_ga(const struct bench_objective *obj, const struct method *m, size_t budget,
                     uint64_t seed, double *best, enum ga_stop *stop)
{
    struct ga_config cfg;
    char err[256];
    size_t evals = 0;
    double running = INFINITY;

    ga_config_preset(m->preset, &cfg);
    if (m->paper) {
        cfg.stratified = 0;
        cfg.clone_retries = 0;
    }
    cfg.max_iterations = budget;
    struct ga *ga = ga_new(obj->space, &cfg, seed, err, sizeof err);
    if (!ga) {
        fprintf(stderr, "bench_ga: %s\n", err);
        exit(1);
    }
    while (ga_done(ga) == GA_RUNNING) {
        const struct ga_candidate *c;
        size_t n, last = 0;
        ga_ask(ga, &c, &n);
        for (size_t i = 0; i < n; i++)
            if (!c[i].clone)
                last = i;
        for (size_t i = 0; i <= last; i++) {
            if (c[i].clone)
                continue;
            double score = 0;
            int failed = obj->eval(obj->ctx, c[i].values, &score) != 0;
            if (!failed && score < running)
                running = score;
            if (evals < MAX_BUDGET + 64)
                best[evals] = running;
            evals++;
            if (ga_tell(ga, i, score, failed, 0, err, sizeof err) < 0) {
                fprintf(stderr, "bench_ga: %s\n", err);
                exit(1);
            }
        }
    }
    *stop = ga_done(ga);
    ga_free(ga);
    return evals;
}

static void run_random(const struct bench_objective *obj, size_t budget, uint64_t seed,
                       double *best)
{
    const struct ga_space *sp = obj->space;
    struct ga_rng rng;
    double values[64], running = INFINITY;
    size_t nbits = 0;
    uint8_t genes[64 * GA_BITS_MAX];

    for (size_t k = 0; k < sp->nvars; k++)
        nbits += ga_codec_bits(&sp->vars[k]);
    ga_rng_seed(&rng, seed ^ 0x5eed5eed5eed5eedu);
    for (size_t e = 0; e < budget; e++) {
        /* uniform over the same encoded space the GA searches */
        for (size_t b = 0; b < nbits; b++)
            genes[b] = (uint8_t)(ga_rng_next(&rng) >> 63);
        ga_codec_decode_all(sp, genes, values);
        double score;
        if (obj->eval(obj->ctx, values, &score) == 0 && score < running)
            running = score;
        best[e] = running;
    }
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static double median(double *v, size_t n)
{
    qsort(v, n, sizeof *v, cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

static void bench(const struct bench_objective *obj)
{
    static const struct method methods[] = {
        {"fast", "fast", 0},           {"medium", "medium", 0},       {"slow", "slow", 0},
        {"fast/p", "fast", 1},         {"medium/p", "medium", 1},     {"slow/p", "slow", 1},
    };
    size_t nmethods = sizeof methods / sizeof methods[0];
    static const size_t budgets[] = {50, 90, 400};
    double curve[MAX_BUDGET + 64];

    printf("objective %s: %s\n", obj->name, obj->about);
    printf("%-7s %-8s %12s %10s %8s %8s  %s\n", "budget", "method", "median best", "GA/random",
           "wins", "meshes", "stops (conv/gen/iter)");
    for (size_t b = 0; b < 3; b++) {
        size_t budget = budgets[b];
        double rnd[MAX_SEEDS], rnd_sorted[MAX_SEEDS];
        for (int s = 0; s < nseeds; s++) {
            run_random(obj, budget, (uint64_t)s, curve);
            rnd[s] = curve[budget - 1];
            rnd_sorted[s] = rnd[s];
        }
        double rnd_med = median(rnd_sorted, nseeds);
        printf("%-7zu %-8s %12.4f %10s %8s %8zu\n", budget, "random", rnd_med, "", "", budget);
        for (size_t p = 0; p < nmethods; p++) {
            double ga[MAX_SEEDS], meshes[MAX_SEEDS];
            int wins = 0, stops[4] = {0};
            for (int s = 0; s < nseeds; s++) {
                enum ga_stop stop;
                size_t evals = run_ga(obj, &methods[p], budget, (uint64_t)s, curve, &stop);
                /* the GA checks max_iterations between generations and may overshoot:
                 * count only its first `budget` meshes, as random search gets */
                size_t used = evals < budget ? evals : budget;
                ga[s] = used ? curve[used - 1] : INFINITY;
                meshes[s] = (double)used;
                wins += ga[s] < rnd[s];
                stops[stop]++;
            }
            double ga_med = median(ga, nseeds);
            printf("%-7zu %-8s %12.4f %10.3f %5d/%-2d %8.0f  %d/%d/%d\n", budget,
                   methods[p].label, ga_med, ga_med / rnd_med, wins, nseeds, median(meshes, nseeds),
                   stops[GA_CONVERGED], stops[GA_MAX_GENERATIONS], stops[GA_MAX_ITERATIONS]);
        }
    }
    printf("(median over %d seeds; /p = the paper's algorithm, without stratified sampling and"
           " clone retries;\n wins = seeds where the GA beat random search with the same seed"
           " index; meshes = median meshes the GA used, at most the budget)\n\n", nseeds);
}

int main(int argc, char **argv)
{
    int ran = 0;
    if (getenv("BENCH_SEEDS")) {
        nseeds = atoi(getenv("BENCH_SEEDS"));
        if (nseeds < 1 || nseeds > MAX_SEEDS) {
            fprintf(stderr, "bench_ga: BENCH_SEEDS must be 1 .. %d\n", MAX_SEEDS);
            return 2;
        }
    }
    for (size_t i = 0; i < sizeof objectives / sizeof objectives[0]; i++) {
        if (argc > 1 && strcmp(argv[1], objectives[i]->name) != 0)
            continue;
        bench(objectives[i]);
        ran++;
    }
    if (!ran) {
        fprintf(stderr, "bench_ga: no objective named \"%s\"\n", argc > 1 ? argv[1] : "");
        return 2;
    }
    return 0;
}
