/* tests/test_ga.c: the genetic algorithm (ga/): encoding at the range ends, each operator on
 * fixed inputs, elitism, clones, the stop rules, presets, determinism and resumable state. */
#include <criterion/criterion.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "../ga/codec.h"
#include "../ga/ga.h"
#include "../ga/gp.h"
#include "../ga/model.h"
#include "../ga/ops.h"
#include "../ga/rng.h"

/* ---- helpers ---- */

static const struct ga_var mixed_vars[] = {
    {"size", GA_REAL, 0.1, 0.7, 0, 0},
    {"smoothing", GA_INT, 0, 10, 0, 4},
    {"algorithm", GA_CATEGORICAL, 0, 0, 5, 0},
    {"recombine", GA_BOOL, 0, 0, 0, 0},
};
static const struct ga_space mixed = {mixed_vars, 4};

/* A smooth bowl with its minimum 0.5 at size 0.4, smoothing 7, algorithm 3, recombine 1. */
static double bowl(const double *v)
{
    double d = (v[0] - 0.4) * 10;
    return 0.5 + d * d + 0.1 * fabs(v[1] - 7) + (v[2] == 3 ? 0 : 1) + (v[3] ? 0 : 0.5);
}

static struct ga *make(const char *preset, uint64_t seed, struct ga_config *override)
{
    struct ga_config cfg;
    char err[256] = "";
    if (override)
        cfg = *override;
    else
        cr_assert_eq(ga_config_preset(preset, &cfg), 0);
    struct ga *ga = ga_new(&mixed, &cfg, seed, err, sizeof err);
    cr_assert_not_null(ga, "ga_new: %s", err);
    return ga;
}

typedef double objective_fn(const double *v, int *failed);

static double bowl_ok(const double *v, int *failed)
{
    *failed = 0;
    return bowl(v);
}

/* Tells every candidate of the current generation still to be told; returns how many. */
static size_t tell_generation(struct ga *ga, objective_fn *f)
{
    const struct ga_candidate *c;
    size_t n, told = 0;
    char err[256];
    cr_assert_eq(ga_ask(ga, &c, &n), 0);
    /* The generation may complete (and c be replaced) on the last tell: read n first and
     * stop at the index that completes it. */
    size_t last = n;
    for (size_t i = 0; i < n; i++)
        if (!c[i].clone && !c[i].told)
            last = i;
    for (size_t i = 0; i < n; i++) {
        if (c[i].clone || c[i].told)
            continue;
        int failed;
        double s = f(c[i].values, &failed);
        cr_assert_eq(ga_tell(ga, i, s, failed, 0, err, sizeof err), 0, "tell: %s", err);
        told++;
        if (i == last)
            break;
    }
    return told;
}

static void run(struct ga *ga, objective_fn *f)
{
    for (int guard = 0; ga_done(ga) == GA_RUNNING; guard++) {
        cr_assert_lt(guard, 10000);
        tell_generation(ga, f);
    }
}

/* A transcript of everything the GA asked, to compare two runs value by value. */
struct transcript {
    double *v;
    size_t n, cap;
};

static void record(struct transcript *t, double x)
{
    if (t->n == t->cap) {
        t->cap = t->cap ? 2 * t->cap : 1024;
        t->v = realloc(t->v, t->cap * sizeof *t->v);
        cr_assert_not_null(t->v);
    }
    t->v[t->n++] = x;
}

/* Runs ga to its end, recording every candidate, the best score and the stop; `check`, when
 * not NULL, sees every generation first. Returns the best score. */
static double run_recorded_check(struct ga *ga, objective_fn *f, struct transcript *t,
                                 void (*check)(const struct ga_candidate *, size_t))
{
    while (ga_done(ga) == GA_RUNNING) {
        const struct ga_candidate *c;
        size_t n;
        ga_ask(ga, &c, &n);
        if (check)
            check(c, n);
        for (size_t i = 0; i < n; i++) {
            for (size_t k = 0; k < ga_nvars(ga); k++)
                record(t, c[i].values[k]);
            record(t, c[i].clone);
        }
        tell_generation(ga, f);
    }
    double best;
    cr_assert_eq(ga_best(ga, NULL, &best), 0);
    record(t, best);
    record(t, ga_done(ga));
    return best;
}

static void run_recorded(struct ga *ga, objective_fn *f, struct transcript *t)
{
    run_recorded_check(ga, f, t, NULL);
}

/* The guided preset's configuration, for a test to change one setting of. */
static struct ga_config guided_config(void)
{
    struct ga_config cfg;
    cr_assert_eq(ga_config_preset("guided", &cfg), 0);
    return cfg;
}

static void assert_same(const struct transcript *a, const struct transcript *b)
{
    cr_assert_eq(a->n, b->n, "transcripts differ in length: %zu vs %zu", a->n, b->n);
    for (size_t i = 0; i < a->n; i++)
        cr_assert_eq(memcmp(&a->v[i], &b->v[i], sizeof(double)), 0,
                     "transcripts differ at %zu: %.17g vs %.17g", i, a->v[i], b->v[i]);
}

/* Runs x and y (the same settings and seed) and other on f: x and y must make the same run and
 * other another one (`what` says what other changes). The GAs stay the caller's. */
static void assert_repeatable_and_changed_by(struct ga *x, struct ga *y, struct ga *other,
                                             objective_fn *f, const char *what)
{
    struct transcript a = {0}, b = {0}, o = {0};
    run_recorded(x, f, &a);
    run_recorded(y, f, &b);
    run_recorded(other, f, &o);
    assert_same(&a, &b);
    cr_assert(a.n != o.n || memcmp(a.v, o.v, a.n * sizeof(double)) != 0, "%s changed nothing",
              what);
    free(a.v);
    free(b.v);
    free(o.v);
}

/* ---- codec ---- */

Test(codec, real_range_ends_are_exact)
{
    /* 0.1 + (0.7 - 0.1) * 1 is 0.69999999999999996 in doubles: the top gene must be max. */
    static const struct {
        double min, max;
        unsigned bits;
    } cases[] = {{0.1, 0.7, 8}, {-5, 5, 8}, {1e-3, 1e3, 12}, {0.3, 0.3, 8}, {-1, 2.2, 1}};
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        struct ga_var v = {"x", GA_REAL, cases[i].min, cases[i].max, 0, cases[i].bits};
        uint32_t top = (1u << cases[i].bits) - 1;
        cr_assert_eq(ga_codec_decode(&v, 0), cases[i].min, "case %zu min", i);
        cr_assert_eq(ga_codec_decode(&v, top), cases[i].max, "case %zu max", i);
        uint32_t g;
        cr_assert_eq(ga_codec_encode(&v, cases[i].min, &g), 0);
        cr_assert_eq(g, 0u);
        cr_assert_eq(ga_codec_encode(&v, cases[i].max, &g), 0);
        cr_assert_eq(g, cases[i].min == cases[i].max ? 0u : top);
    }
}

Test(codec, real_round_trip_every_gene)
{
    struct ga_var v = {"x", GA_REAL, -5, 5, 0, 8};
    double prev = -INFINITY;
    for (uint32_t g = 0; g < 256; g++) {
        double x = ga_codec_decode(&v, g);
        uint32_t back;
        cr_assert_gt(x, prev, "decoding must be increasing at gene %u", g);
        prev = x;
        cr_assert_eq(ga_codec_encode(&v, x, &back), 0);
        cr_assert_eq(back, g, "gene %u -> %.17g -> gene %u", g, x, back);
    }
}

Test(codec, int_rounds)
{
    struct ga_var v = {"n", GA_INT, 0, 10, 0, 4};
    static const struct {
        uint32_t gene;
        double value;
    } cases[] = {{0, 0}, {15, 10}, {7, 5 /* 4.67 */}, {1, 1 /* 0.67 */}, {3, 2}, {14, 9}};
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++)
        cr_assert_eq(ga_codec_decode(&v, cases[i].gene), cases[i].value, "gene %u",
                     cases[i].gene);
    for (int n = 0; n <= 10; n++) {
        uint32_t g;
        cr_assert_eq(ga_codec_encode(&v, n, &g), 0);
        cr_assert_eq(ga_codec_decode(&v, g), n, "int %d does not round-trip", n);
    }
}

Test(codec, categorical_and_bool_bands)
{
    struct ga_var cat = {"alg", GA_CATEGORICAL, 0, 0, 3, 8};
    struct ga_var flag = {"b", GA_BOOL, 0, 0, 0, 8};
    /* floor(g * 3 / 256): bands 0..85, 86..170, 171..255 */
    cr_assert_eq(ga_codec_decode(&cat, 0), 0);
    cr_assert_eq(ga_codec_decode(&cat, 85), 0);
    cr_assert_eq(ga_codec_decode(&cat, 86), 1);
    cr_assert_eq(ga_codec_decode(&cat, 170), 1);
    cr_assert_eq(ga_codec_decode(&cat, 171), 2);
    cr_assert_eq(ga_codec_decode(&cat, 255), 2);
    cr_assert_eq(ga_codec_decode(&flag, 127), 0);
    cr_assert_eq(ga_codec_decode(&flag, 128), 1);
    for (int i = 0; i < 3; i++) {
        uint32_t g;
        cr_assert_eq(ga_codec_encode(&cat, i, &g), 0);
        cr_assert_eq(ga_codec_decode(&cat, g), i);
    }
    /* A categorical whose count equals 2^bits uses every gene for exactly one value. */
    struct ga_var full = {"f", GA_CATEGORICAL, 0, 0, 4, 2};
    for (uint32_t g = 0; g < 4; g++)
        cr_assert_eq(ga_codec_decode(&full, g), g);
}

Test(codec, encode_rejects_outside_domain)
{
    struct ga_var r = {"x", GA_REAL, 0, 1, 0, 8};
    struct ga_var n = {"n", GA_INT, 0, 10, 0, 8};
    struct ga_var c = {"c", GA_CATEGORICAL, 0, 0, 3, 8};
    uint32_t g;
    cr_assert_eq(ga_codec_encode(&r, 1.0000001, &g), GA_EINVAL);
    cr_assert_eq(ga_codec_encode(&r, -0.1, &g), GA_EINVAL);
    cr_assert_eq(ga_codec_encode(&r, NAN, &g), GA_EINVAL);
    cr_assert_eq(ga_codec_encode(&n, 2.5, &g), GA_EINVAL);
    cr_assert_eq(ga_codec_encode(&n, 11, &g), GA_EINVAL);
    cr_assert_eq(ga_codec_encode(&c, 3, &g), GA_EINVAL);
    cr_assert_eq(ga_codec_encode(&c, 0.5, &g), GA_EINVAL);
    cr_assert_eq(ga_codec_encode(&c, -1, &g), GA_EINVAL);
}

Test(codec, genes_are_msb_first)
{
    uint8_t chromo[8] = {0};
    ga_codec_set(chromo, 2, 4, 0xB); /* 1011 */
    uint8_t want[8] = {0, 0, 1, 0, 1, 1, 0, 0};
    cr_assert_arr_eq(chromo, want, 8);
    cr_assert_eq(ga_codec_get(chromo, 2, 4), 0xBu);
    cr_assert_eq(ga_codec_get(chromo, 0, 8), 0x2Cu);
}

/* ---- operators ---- */

Test(ops, one_point_crossover)
{
    uint8_t a[8] = {1, 1, 1, 1, 1, 1, 1, 1}, b[8] = {0, 1, 0, 1, 0, 1, 0, 1};
    uint8_t c1[8], c2[8];
    ga_ops_crossover(a, b, 8, 3, c1, c2);
    uint8_t w1[8] = {1, 1, 1, 1, 0, 1, 0, 1}, w2[8] = {0, 1, 0, 1, 1, 1, 1, 1};
    cr_assert_arr_eq(c1, w1, 8);
    cr_assert_arr_eq(c2, w2, 8);
}

Test(ops, mutation_rate_extremes_and_mean)
{
    struct ga_rng rng;
    uint8_t x[64] = {0}, zero[64] = {0};
    ga_rng_seed(&rng, 1);
    cr_assert_eq(ga_ops_mutate(x, 64, 0, &rng), 0u);
    cr_assert_arr_eq(x, zero, 64);
    cr_assert_eq(ga_ops_mutate(x, 64, 1, &rng), 64u);
    for (int i = 0; i < 64; i++)
        cr_assert_eq(x[i], 1);
    size_t flips = 0;
    for (int rep = 0; rep < 1000; rep++)
        flips += ga_ops_mutate(x, 64, 0.05, &rng);
    /* 64000 bits at 5 %: mean 3200, sd ~55 */
    cr_assert(flips > 2900 && flips < 3500, "flips %zu", flips);
}

Test(ops, fitness_from_scores)
{
    /* worst 3, best 1, n 4: slice (3 - 1) / 4 = 0.5; failure 0 however low its score */
    double score[] = {1, 2, 3, -100};
    int failed[] = {0, 0, 0, 1};
    double f[4];
    ga_ops_fitness(score, failed, 4, f);
    cr_assert_eq(f[0], 2.5);
    cr_assert_eq(f[1], 1.5);
    cr_assert_eq(f[2], 0.5);
    cr_assert_eq(f[3], 0.0);

    double same[] = {7, 7, 7};
    int ok[] = {0, 1, 0};
    ga_ops_fitness(same, ok, 3, f);
    cr_assert(f[0] == 1 && f[1] == 0 && f[2] == 1);

    int allfail[] = {1, 1, 1};
    ga_ops_fitness(same, allfail, 3, f);
    cr_assert(f[0] == 1 && f[1] == 1 && f[2] == 1);
}

Test(ops, roulette_follows_fitness)
{
    struct ga_rng rng;
    ga_rng_seed(&rng, 7);
    double only[] = {0, 2, 0};
    for (int i = 0; i < 1000; i++)
        cr_assert_eq(ga_ops_roulette(only, 3, &rng), 1u);
    double w[] = {1, 3};
    int hits = 0;
    for (int i = 0; i < 20000; i++)
        hits += ga_ops_roulette(w, 2, &rng) == 1;
    cr_assert(hits > 14700 && hits < 15300, "index 1 drawn %d of 20000, want ~15000", hits);
    double none[] = {0, 0, 0, 0};
    int seen[4] = {0};
    for (int i = 0; i < 400; i++)
        seen[ga_ops_roulette(none, 4, &rng)]++;
    for (int i = 0; i < 4; i++)
        cr_assert_gt(seen[i], 50, "zero fitness must draw uniformly");
}

Test(ops, tournament_prefers_low_scores_and_successes)
{
    struct ga_rng rng;
    ga_rng_seed(&rng, 3);
    double score[] = {5, 1, 3, 0};
    int failed[] = {0, 0, 0, 1};
    int wins[4] = {0};
    for (int i = 0; i < 4000; i++)
        wins[ga_ops_tournament(score, failed, 4, 2, &rng)]++;
    /* k = 2 with replacement: P(index 1 wins) = 1 - (3/4)^2 = 7/16 */
    cr_assert(wins[1] > 1600 && wins[1] < 1900, "best won %d", wins[1]);
    /* the failure wins only against itself: 1/16 */
    cr_assert(wins[3] > 150 && wins[3] < 350, "failure won %d", wins[3]);
    cr_assert_gt(wins[1], wins[2]);
    cr_assert_gt(wins[2], wins[0]);
}

/* ---- random generator ---- */

Test(rng, sequence_is_pinned)
{
    /* splitmix64(0) is 0xe220a8397b1dcdaf (Vigna's reference); the xoshiro256** outputs for
     * seed 42 are pinned so that any change to the generator, which would change every run
     * of every job, fails here. */
    struct ga_rng rng;
    ga_rng_seed(&rng, 0);
    cr_assert_eq(rng.s[0], 0xe220a8397b1dcdafu);
    ga_rng_seed(&rng, 42);
    cr_assert_eq(ga_rng_next(&rng), 0x15780b2e0c2ec716u);
    cr_assert_eq(ga_rng_next(&rng), 0x6104d9866d113a7eu);
    cr_assert_eq(ga_rng_next(&rng), 0xae17533239e499a1u);
}

Test(rng, normal_draws_are_standard)
{
    struct ga_rng a, b;
    double sum = 0, sq = 0;
    ga_rng_seed(&a, 11);
    ga_rng_seed(&b, 11);
    for (int i = 0; i < 20000; i++) {
        double x = ga_rng_normal(&a);
        cr_assert_eq(x, ga_rng_normal(&b), "same seed, same draws");
        sum += x;
        sq += x * x;
    }
    double mean = sum / 20000, var = sq / 20000 - mean * mean;
    cr_assert_lt(fabs(mean), 0.03, "mean %g", mean);
    cr_assert_lt(fabs(var - 1), 0.05, "variance %g", var);
}

Test(rng, bounded_draws)
{
    struct ga_rng rng;
    int seen[5] = {0};
    ga_rng_seed(&rng, 9);
    for (int i = 0; i < 5000; i++) {
        uint64_t k = ga_rng_below(&rng, 5);
        cr_assert_lt(k, 5u);
        seen[k]++;
        double u = ga_rng_uniform(&rng);
        cr_assert(u >= 0 && u < 1);
    }
    for (int i = 0; i < 5; i++)
        cr_assert(seen[i] > 850 && seen[i] < 1150, "value %d seen %d", i, seen[i]);
}

/* ---- configuration ---- */

Test(config, presets_are_table_1)
{
    static const struct {
        const char *name;
        size_t init, pop;
        unsigned gens;
        double pc, pm;
        size_t conv_n;
        double tol;
        size_t maxit;
        unsigned guided;
    } t[] = {
        {"fast", 20, 10, 20, 1.00, 0.001, 5, 0.1, 50, 0},
        {"medium", 40, 20, 20, 1.00, 0.001, 5, 0.1, 90, 0},
        {"slow", 60, 30, 20, 0.80, 0.05, 7, 0.1, 400, 0},
        /* beyond the paper: the default of jobs (ga/README.md) */
        {"guided", 10, 4, 10000, 1.00, 0.02, 0, 0.1, 90, 24},
    };
    for (size_t i = 0; i < sizeof t / sizeof t[0]; i++) {
        struct ga_config c;
        cr_assert_eq(ga_config_preset(t[i].name, &c), 0);
        cr_assert_eq(c.initial_population, t[i].init, "%s", t[i].name);
        cr_assert_eq(c.population, t[i].pop, "%s", t[i].name);
        cr_assert_eq(c.max_generations, t[i].gens, "%s", t[i].name);
        cr_assert_eq(c.crossover, t[i].pc, "%s", t[i].name);
        cr_assert_eq(c.mutation, t[i].pm, "%s", t[i].name);
        cr_assert_eq(c.converge_n, t[i].conv_n, "%s", t[i].name);
        cr_assert_eq(c.converge_tol, t[i].tol, "%s", t[i].name);
        cr_assert_eq(c.max_iterations, t[i].maxit, "%s", t[i].name);
        cr_assert_eq(c.selection, GA_ROULETTE);
        cr_assert_eq(c.stratified, 1, "beyond the paper, on by default");
        cr_assert_eq(c.clone_retries, 1u);
        cr_assert_eq(c.guided, t[i].guided, "%s", t[i].name);
        cr_assert_eq(c.surrogate, t[i].guided ? GA_SURROGATE_GP : GA_SURROGATE_PARZEN, "%s",
                     t[i].name);
        cr_assert_eq(c.acquisition, t[i].guided ? GA_ACQUISITION_CLIMB : GA_ACQUISITION_POOL,
                     "%s", t[i].name);
    }
    /* Table 1's presets also under names that say where they come from */
    static const char *const paper[][2] = {
        {"fast", "paper-fast"}, {"medium", "paper-medium"}, {"slow", "paper-slow"}};
    for (size_t i = 0; i < 3; i++) {
        struct ga_config a, b;
        memset(&a, 0, sizeof a);
        memset(&b, 0, sizeof b);
        cr_assert_eq(ga_config_preset(paper[i][0], &a), 0);
        cr_assert_eq(ga_config_preset(paper[i][1], &b), 0, "%s", paper[i][1]);
        cr_assert_eq(memcmp(&a, &b, sizeof a), 0, "%s is %s", paper[i][1], paper[i][0]);
    }
    struct ga_config c;
    cr_assert_eq(ga_config_preset("turbo", &c), GA_EINVAL);
    cr_assert_eq(ga_config_preset(NULL, &c), GA_EINVAL);
}

/* libuv's convention: negative errno values, a named code only where errno has no word. */
Test(config, error_codes_are_negative_errno)
{
    cr_assert_eq(GA_EINVAL, -EINVAL);
    cr_assert_eq(GA_ENOMEM, -ENOMEM);
    cr_assert_eq(GA_ENOENT, -ENOENT);
    cr_assert_lt(GA_ESTATE, -200, "outside errno's range");
    cr_assert_str_eq(ga_strerror(GA_EINVAL), "invalid argument");
    cr_assert_str_eq(ga_strerror(GA_ENOMEM), "out of memory");
    cr_assert_str_eq(ga_strerror(GA_ENOENT), "no such entry");
    cr_assert_str_eq(ga_strerror(GA_ESTATE), "not allowed in the current state");
    cr_assert_str_eq(ga_strerror(0), "success");
    cr_assert_str_eq(ga_strerror(-99999), "unknown error");
}

Test(config, bad_space_and_config_are_reported)
{
    struct ga_config cfg;
    char err[256];
    ga_config_preset("fast", &cfg);

    struct ga_var inverted[] = {{"size", GA_REAL, 2, 1, 0, 0}};
    struct ga_space s1 = {inverted, 1};
    cr_assert_null(ga_new(&s1, &cfg, 1, err, sizeof err));
    cr_assert_not_null(strstr(err, "size"), "message names the variable: %s", err);

    struct ga_var crowded[] = {{"alg", GA_CATEGORICAL, 0, 0, 5, 2}};
    struct ga_space s2 = {crowded, 1};
    cr_assert_null(ga_new(&s2, &cfg, 1, err, sizeof err));
    cr_assert_not_null(strstr(err, "alg"), "%s", err);

    struct ga_var wide[] = {{"x", GA_REAL, 0, 1, 0, 31}};
    struct ga_space s3 = {wide, 1};
    cr_assert_null(ga_new(&s3, &cfg, 1, err, sizeof err));

    struct ga_var fractional[] = {{"n", GA_INT, 0, 2.5, 0, 0}};
    struct ga_space s4 = {fractional, 1};
    cr_assert_null(ga_new(&s4, &cfg, 1, err, sizeof err));

    struct ga_space none = {mixed_vars, 0};
    cr_assert_null(ga_new(&none, &cfg, 1, err, sizeof err));

    struct ga_config bad = cfg;
    bad.mutation = 1.5;
    cr_assert_null(ga_new(&mixed, &bad, 1, err, sizeof err));
    cr_assert_not_null(strstr(err, "mutation"), "%s", err);
    bad = cfg;
    bad.population = 0;
    cr_assert_null(ga_new(&mixed, &bad, 1, err, sizeof err));
    bad = cfg;
    bad.max_generations = 0;
    cr_assert_null(ga_new(&mixed, &bad, 1, NULL, 0)); /* err may be NULL */
}

/* ---- ask / tell ---- */

Test(ga, first_generation_and_tell_errors)
{
    struct ga *ga = make("fast", 1, NULL);
    const struct ga_candidate *c;
    size_t n;
    char err[256];

    cr_assert_eq(ga_tell(ga, 0, 1, 0, 0, err, sizeof err), GA_ESTATE, "tell before ask");
    cr_assert_eq(ga_ask(ga, &c, &n), 0);
    cr_assert_eq(n, 20u);
    for (size_t i = 0; i < n; i++) {
        cr_assert(c[i].values[0] >= 0.1 && c[i].values[0] <= 0.7);
        cr_assert(c[i].values[1] >= 0 && c[i].values[1] <= 10);
        cr_assert_eq(c[i].values[1], round(c[i].values[1]));
        cr_assert(c[i].values[2] >= 0 && c[i].values[2] < 5);
        cr_assert(c[i].values[3] == 0 || c[i].values[3] == 1);
        cr_assert(!c[i].told && !c[i].seeded);
    }
    cr_assert_eq(ga_best(ga, NULL, NULL), GA_ENOENT);
    cr_assert_eq(ga_tell(ga, 20, 1, 0, 0, err, sizeof err), GA_EINVAL);
    cr_assert_eq(ga_tell(ga, 0, NAN, 0, 0, err, sizeof err), GA_EINVAL);
    cr_assert_eq(ga_tell(ga, 0, INFINITY, 0, 0, err, sizeof err), GA_EINVAL);
    cr_assert_eq(ga_tell(ga, 0, 2.0, 0, 0, err, sizeof err), 0);
    cr_assert_eq(ga_tell(ga, 0, 1.0, 0, 0, err, sizeof err), GA_ESTATE, "told twice");
    cr_assert(c[0].told && c[0].score == 2.0);
    /* asking again mid-generation returns the same candidates */
    const struct ga_candidate *again;
    size_t n2;
    ga_ask(ga, &again, &n2);
    cr_assert_eq(again, c);
    cr_assert_eq(n2, n);
    ga_free(ga);
}

Test(ga, tell_order_does_not_matter)
{
    struct ga *a = make("fast", 11, NULL), *b = make("fast", 11, NULL);
    const struct ga_candidate *ca, *cb;
    size_t na, nb;
    char err[256];
    ga_ask(a, &ca, &na);
    ga_ask(b, &cb, &nb);
    cr_assert_eq(na, nb);
    /* a in order, b in reverse; scores from the values, so both get the same */
    int fa[64], fb[64];
    for (size_t i = 0; i < na; i++) {
        fa[i] = ca[i].clone;
        fb[i] = cb[nb - 1 - i].clone;
    }
    for (size_t i = 0; i < na; i++)
        if (!fa[i])
            cr_assert_eq(ga_tell(a, i, bowl(ca[i].values), 0, 0, err, sizeof err), 0);
    for (size_t i = 0; i < nb; i++) {
        size_t j = nb - 1 - i;
        if (!fb[i])
            cr_assert_eq(ga_tell(b, j, bowl(cb[j].values), 0, 0, err, sizeof err), 0);
    }
    ga_ask(a, &ca, &na);
    ga_ask(b, &cb, &nb);
    cr_assert_eq(na, 10u);
    cr_assert_eq(na, nb);
    for (size_t i = 0; i < na; i++)
        cr_assert_arr_eq(ca[i].values, cb[i].values, 4 * sizeof(double), "child %zu", i);
    ga_free(a);
    ga_free(b);
}

static double fails_above_half(const double *v, int *failed)
{
    *failed = v[0] > 0.4;
    return *failed ? -1000 : bowl(v); /* a failure's score is ignored, however good */
}

Test(ga, failures_are_never_best)
{
    struct ga *ga = make("fast", 5, NULL);
    run(ga, fails_above_half);
    double v[4], s;
    cr_assert_eq(ga_best(ga, v, &s), 0);
    cr_assert_leq(v[0], 0.4);
    cr_assert_eq(s, bowl(v));
    struct ga_stats st;
    ga_stats(ga, &st);
    cr_assert_gt(st.failures, 0u);
    ga_free(ga);

    /* when everything fails there is no best */
    struct ga_config cfg;
    ga_config_preset("fast", &cfg);
    cfg.max_generations = 2;
    ga = make(NULL, 5, &cfg);
    const struct ga_candidate *c;
    size_t n;
    ga_ask(ga, &c, &n);
    for (size_t i = 0; i < n; i++)
        if (!c[i].clone)
            ga_tell(ga, i, 0, 1, 0, NULL, 0);
    cr_assert_eq(ga_best(ga, v, &s), GA_ENOENT);
    ga_free(ga);
}

/* Parents are visible in the serialized state: after every generation the best evaluation so
 * far must be among them (paper: generational elitism), and the best never gets worse. */
Test(ga, elitism_keeps_the_best)
{
    struct ga_config cfg;
    ga_config_preset("slow", &cfg);
    cfg.converge_n = 0;
    cfg.max_iterations = 0;
    struct ga *ga = make(NULL, 21, &cfg);
    double prev = INFINITY;
    int generations = 0;
    while (ga_done(ga) == GA_RUNNING) {
        tell_generation(ga, bowl_ok);
        generations++;
        double best;
        cr_assert_eq(ga_best(ga, NULL, &best), 0);
        cr_assert_leq(best, prev);
        prev = best;
        json_t *st = ga_to_json(ga);
        cr_assert_not_null(st);
        json_t *parents = json_object_get(st, "parents");
        int found = 0;
        for (size_t i = 0; i < json_array_size(parents); i++) {
            json_t *s = json_object_get(json_array_get(parents, i), "score");
            found |= json_is_number(s) && json_number_value(s) == best;
        }
        cr_assert(found, "generation %d: best %g is not a parent", generations, best);
        cr_assert_eq(json_array_size(parents), 30u);
        json_decref(st);
    }
    cr_assert_eq(ga_done(ga), GA_MAX_GENERATIONS);
    ga_free(ga);
}

/* ---- clones ---- */

static double fails_sometimes(const double *v, int *failed)
{
    *failed = v[2] == 4;
    return bowl(v);
}


static const struct ga_var tiny_vars[] = {
    {"a", GA_BOOL, 0, 0, 0, 1},
    {"b", GA_CATEGORICAL, 0, 0, 2, 1},
};
static const struct ga_space tiny = {tiny_vars, 2}; /* 4 parameter sets in all */

static int evaluations;
static double tiny_score(const double *v, int *failed)
{
    evaluations++;
    *failed = v[0] == 1 && v[1] == 1;
    return v[0] + 2 * v[1];
}

Test(ga, clones_are_looked_up_not_evaluated)
{
    struct ga_config cfg;
    ga_config_preset("slow", &cfg);
    cfg.initial_population = 8;
    cfg.population = 4;
    cfg.converge_n = 0;
    char err[256];
    struct ga *ga = ga_new(&tiny, &cfg, 2, err, sizeof err);
    cr_assert_not_null(ga, "%s", err);

    const struct ga_candidate *c;
    size_t n, siblings = 0;
    ga_ask(ga, &c, &n);
    cr_assert_eq(n, 8u);
    /* 8 candidates over 4 sets: at least 4 are siblings, each naming an earlier original */
    for (size_t i = 0; i < n; i++) {
        if (c[i].clone != GA_CLONE_SIBLING)
            continue;
        siblings++;
        cr_assert_lt(c[i].clone_of, i);
        cr_assert_eq(c[c[i].clone_of].clone, GA_CLONE_NONE);
        cr_assert_arr_eq(c[i].values, c[c[i].clone_of].values, 2 * sizeof(double));
        cr_assert_eq(ga_tell(ga, i, 1, 0, 0, err, sizeof err), GA_ESTATE, "told a clone");
    }
    cr_assert_geq(siblings, 4u);

    evaluations = 0;
    run(ga, tiny_score);
    struct ga_stats st;
    ga_stats(ga, &st);
    /* the whole space is 4 sets: after that every child is a history clone, generations
     * complete by themselves and the run ends on max_generations */
    cr_assert_leq(evaluations, 4);
    cr_assert_eq(st.meshes, (size_t)evaluations);
    cr_assert_eq(st.history, st.meshes);
    cr_assert_eq(ga_done(ga), GA_MAX_GENERATIONS);
    cr_assert_eq(st.generation, 20u);
    cr_assert_geq(st.clones, siblings + 4 * 19 - 4, "clones %zu", st.clones);
    double v[2], s;
    cr_assert_eq(ga_best(ga, v, &s), 0);
    cr_assert(v[0] == 0 && v[1] == 0 && s == 0);
    ga_free(ga);
}

/* With pm = 0.001 most children of the fast preset repeat a parent: they arrive as history
 * clones, already told with the score (or failure) of the earlier evaluation. */
Test(ga, history_clone_carries_score_and_failure)
{
    struct ga *ga = make("fast", 4, NULL);
    int history_clones = 0;
    tell_generation(ga, fails_sometimes);
    while (ga_done(ga) == GA_RUNNING) {
        const struct ga_candidate *c;
        size_t n;
        ga_ask(ga, &c, &n);
        for (size_t i = 0; i < n; i++) {
            if (c[i].clone != GA_CLONE_HISTORY)
                continue;
            history_clones++;
            int failed;
            double s = fails_sometimes(c[i].values, &failed);
            cr_assert(c[i].told);
            cr_assert_eq(c[i].failed, failed);
            if (!failed)
                cr_assert_eq(c[i].score, s);
        }
        tell_generation(ga, fails_sometimes);
    }
    cr_assert_gt(history_clones, 0);
    struct ga_stats st;
    ga_stats(ga, &st);
    cr_assert_eq(st.history, st.meshes, "a clone is never evaluated twice");
    ga_free(ga);
}

Test(ga, external_scores_do_not_count_as_meshes)
{
    struct ga_config cfg;
    ga_config_preset("fast", &cfg);
    cfg.converge_n = 0;
    cfg.max_iterations = 25;
    struct ga *ga = make(NULL, 8, &cfg);
    /* every score comes from the cache: max_iterations never triggers */
    while (ga_done(ga) == GA_RUNNING) {
        const struct ga_candidate *c;
        size_t n, last = 0;
        ga_ask(ga, &c, &n);
        for (size_t i = 0; i < n; i++)
            if (!c[i].clone)
                last = i;
        for (size_t i = 0; i <= last; i++)
            if (!c[i].clone)
                cr_assert_eq(ga_tell(ga, i, bowl(c[i].values), 0, 1, NULL, 0), 0);
    }
    struct ga_stats st;
    ga_stats(ga, &st);
    cr_assert_eq(ga_done(ga), GA_MAX_GENERATIONS);
    cr_assert_eq(st.meshes, 0u);
    cr_assert_gt(st.external, 25u);
    cr_assert_eq(st.external, st.history);
    ga_free(ga);
}

/* ---- stopping ---- */

Test(stop, max_iterations_counts_meshes)
{
    static const char *names[] = {"fast", "medium", "slow", "guided"};
    for (int p = 0; p < 4; p++) {
        struct ga_config cfg;
        ga_config_preset(names[p], &cfg);
        cfg.converge_n = 0;
        cfg.max_generations = 100; /* slow's clones would end it on generations first */
        struct ga *ga = make(NULL, 31, &cfg);
        run(ga, bowl_ok);
        struct ga_stats st;
        ga_stats(ga, &st);
        cr_assert_eq(ga_done(ga), GA_MAX_ITERATIONS, "%s stopped: %s", names[p],
                     ga_stop_name(ga_done(ga)));
        /* the last generation is cut to the budget: never one mesh more */
        cr_assert_eq(st.meshes, cfg.max_iterations, "%s: %zu meshes for a budget of %zu",
                     names[p], st.meshes, cfg.max_iterations);
        ga_free(ga);
    }
}

Test(stop, max_generations)
{
    struct ga_config cfg;
    ga_config_preset("medium", &cfg);
    cfg.converge_n = 0;
    cfg.max_iterations = 0;
    cfg.max_generations = 3;
    struct ga *ga = make(NULL, 3, &cfg);
    int asked = 0;
    while (ga_done(ga) == GA_RUNNING) {
        tell_generation(ga, bowl_ok);
        asked++;
    }
    struct ga_stats st;
    ga_stats(ga, &st);
    cr_assert_eq(ga_done(ga), GA_MAX_GENERATIONS);
    cr_assert_eq(st.generation, 3u);
    cr_assert_leq(asked, 3);
    const struct ga_candidate *c;
    size_t n;
    ga_ask(ga, &c, &n);
    cr_assert_eq(n, 0u, "a stopped GA asks nothing");
    cr_assert_eq(ga_tell(ga, 0, 1, 0, 0, NULL, 0), GA_ESTATE);
    ga_free(ga);
}

static double flat(const double *v, int *failed)
{
    *failed = 0;
    return 2.0 + v[0] * 0.01; /* all within 0.006 */
}

static double steep(const double *v, int *failed)
{
    *failed = 0;
    return 1000 * v[0] + 100 * v[1]; /* distinct sets are >= 2.3 apart */
}

Test(stop, convergence_on_the_best_n_of_the_history)
{
    struct ga *ga = make("fast", 4, NULL);
    tell_generation(ga, flat);
    cr_assert_eq(ga_done(ga), GA_CONVERGED, "stopped: %s", ga_stop_name(ga_done(ga)));
    struct ga_stats st;
    ga_stats(ga, &st);
    cr_assert_eq(st.generation, 1u);
    ga_free(ga);

    ga = make("fast", 4, NULL);
    run(ga, steep);
    cr_assert_neq(ga_done(ga), GA_CONVERGED);
    ga_free(ga);

    /* 5 within 0.1 but only 4 successes: not converged; failures are not counted */
    struct ga_config cfg;
    ga_config_preset("fast", &cfg);
    cfg.initial_population = 8;
    cfg.population = 4;
    ga = make(NULL, 4, &cfg);
    const struct ga_candidate *c;
    size_t n;
    ga_ask(ga, &c, &n);
    size_t ok = 0, last = 0;
    for (size_t i = 0; i < n; i++)
        if (!c[i].clone)
            last = i;
    for (size_t i = 0; i <= last; i++)
        if (!c[i].clone)
            ga_tell(ga, i, 1.0, ok++ >= 4, 0, NULL, 0);
    cr_assert_eq(ga_done(ga), GA_RUNNING);
    ga_free(ga);
}

/* ---- seeds ---- */

Test(seed, designs_lead_the_first_generation_exactly)
{
    struct ga *ga = make("fast", 6, NULL);
    double defaults[4] = {0.4321, 7, 3, 1}; /* 0.4321 is not on the 8-bit grid */
    double other[4] = {0.7, 0, 0, 0};
    char err[256];
    cr_assert_eq(ga_seed_design(ga, defaults, err, sizeof err), 0, "%s", err);
    cr_assert_eq(ga_seed_design(ga, other, err, sizeof err), 0, "%s", err);
    double bad[4] = {0.8, 7, 3, 1};
    cr_assert_eq(ga_seed_design(ga, bad, err, sizeof err), GA_EINVAL);
    cr_assert_not_null(strstr(err, "size"), "%s", err);
    double badcat[4] = {0.4, 7, 5, 1};
    cr_assert_eq(ga_seed_design(ga, badcat, err, sizeof err), GA_EINVAL);

    const struct ga_candidate *c;
    size_t n;
    ga_ask(ga, &c, &n);
    cr_assert_eq(n, 20u);
    cr_assert_arr_eq(c[0].values, defaults, sizeof defaults);
    cr_assert_arr_eq(c[1].values, other, sizeof other);
    cr_assert(c[0].seeded && c[1].seeded && !c[2].seeded);
    cr_assert_eq(ga_seed_design(ga, defaults, err, sizeof err), GA_ESTATE, "too late");

    /* the result is never worse than the seeded default */
    run(ga, bowl_ok);
    double s;
    ga_best(ga, NULL, &s);
    cr_assert_leq(s, bowl(defaults));
    ga_free(ga);

    struct ga_config cfg;
    ga_config_preset("fast", &cfg);
    cfg.initial_population = 2;
    ga = make(NULL, 6, &cfg);
    cr_assert_eq(ga_seed_design(ga, defaults, NULL, 0), 0);
    cr_assert_eq(ga_seed_design(ga, defaults, NULL, 0), 0);
    cr_assert_eq(ga_seed_design(ga, defaults, NULL, 0), GA_ESTATE, "more than fit");
    ga_ask(ga, &c, &n);
    cr_assert_eq(c[1].clone, GA_CLONE_SIBLING, "a repeated seed is a clone");
    ga_free(ga);
}

/* ---- determinism and state ---- */

Test(state, same_seed_same_run)
{
    struct ga *x = make("slow", 77, NULL), *y = make("slow", 77, NULL), *z = make("slow", 78, NULL);
    assert_repeatable_and_changed_by(x, y, z, bowl_ok, "another seed");
    ga_free(x);
    ga_free(y);
    ga_free(z);
}

/* Text through JSON and back (a new reference). */
static json_t *through_text(json_t *v)
{
    char *text = json_dumps(v, JSON_COMPACT);
    json_error_t jerr;
    cr_assert_not_null(text);
    json_decref(v);
    v = json_loads(text, 0, &jerr);
    free(text);
    cr_assert_not_null(v, "%s", jerr.text);
    return v;
}

/* The history entries from..to-1 as ga_history_json gives them (a new array). */
static json_t *history_entries(const struct ga *ga, size_t from, size_t to)
{
    json_t *arr = json_array();
    cr_assert_not_null(arr);
    for (size_t h = from; h < to; h++) {
        json_t *e = ga_history_json(ga, h);
        cr_assert_not_null(e, "entry %zu", h);
        cr_assert_eq(json_array_append_new(arr, e), 0);
    }
    return arr;
}

/* A copy of ga read back from its head and its entries, each through JSON text. */
static struct ga *reload_parts(const struct ga *ga)
{
    char err[256] = "";
    json_t *head = ga_to_json_head(ga);
    cr_assert_not_null(head);
    cr_assert_null(json_object_get(head, "history"), "the head holds no entries");
    cr_assert_eq(json_integer_value(json_object_get(head, "history_length")),
                 (json_int_t)ga_history_length(ga));
    head = through_text(head);
    json_t *entries = through_text(history_entries(ga, 0, ga_history_length(ga)));
    struct ga *copy = ga_from_json_history(head, entries, err, sizeof err);
    cr_assert_not_null(copy, "ga_from_json_history: %s", err);
    size_t n;
    ga_history_changes(copy, &n);
    cr_assert_eq(n, 0u, "a GA read back has changed nothing yet");
    json_decref(head);
    json_decref(entries);
    return copy;
}

static struct ga *reload(const struct ga *ga)
{
    char err[256] = "";
    json_t *st = ga_to_json(ga);
    cr_assert_not_null(st);
    char *text = json_dumps(st, JSON_COMPACT);
    json_decref(st);
    json_error_t jerr;
    json_t *back = json_loads(text, 0, &jerr);
    cr_assert_not_null(back, "%s", jerr.text);
    struct ga *whole = ga_from_json(back, err, sizeof err);
    cr_assert_not_null(whole, "ga_from_json: %s", err);
    /* the reloaded state serializes to the same text */
    json_t *again = ga_to_json(whole);
    char *text2 = json_dumps(again, JSON_COMPACT);
    cr_assert_str_eq(text, text2);
    free(text2);
    json_decref(again);
    json_decref(back);
    ga_free(whole);
    /* ...and so does the state read back from its parts, which is what the run goes on from */
    struct ga *copy = reload_parts(ga);
    again = ga_to_json(copy);
    text2 = json_dumps(again, JSON_COMPACT);
    cr_assert_str_eq(text, text2, "the state in parts reads back as another state");
    free(text);
    free(text2);
    json_decref(again);
    return copy;
}


/* Checkpoint at every kind of point (before start with seeds, mid-generation, between
 * generations), resume from the JSON text, and the rest of the run is identical. */
Test(state, resume_continues_identically)
{
    /* guided twice: with observations (a guided generation 1) and without (the pairwise
     * one), both with the sweep and neighbours of later generations */
    static const char *names[] = {"fast", "slow", "guided", "guided"};
    for (int p = 0; p < 4; p++) {
        for (int stop_after = 0; stop_after < 40; stop_after += 7) {
            struct ga *orig = make(names[p], 1234, NULL);
            double defaults[4] = {0.333, 2, 1, 0};
            if (p == 2) { /* observations from elsewhere travel in the state too */
                double prior[4] = {0.4, 7, 2, 1}, bad[4] = {0.7, 0, 0, 0};
                cr_assert_eq(ga_observe(orig, prior, 0.9, 0, NULL, 0), 0);
                cr_assert_eq(ga_observe(orig, bad, 0, 1, NULL, 0), 0);
            }
            ga_seed_design(orig, defaults, NULL, 0);
            struct ga *copy = NULL;
            int tells = 0;
            if (stop_after == 0)
                copy = reload(orig);
            while (!copy && ga_done(orig) == GA_RUNNING) {
                const struct ga_candidate *c;
                size_t n;
                ga_ask(orig, &c, &n);
                for (size_t i = 0; i < n && !copy; i++) {
                    if (c[i].clone || c[i].told)
                        continue;
                    int failed;
                    double s = fails_sometimes(c[i].values, &failed);
                    int was_last = 0;
                    size_t untold = 0;
                    for (size_t j = 0; j < n; j++)
                        untold += !c[j].clone && !c[j].told;
                    was_last = untold == 1;
                    cr_assert_eq(ga_tell(orig, i, s, failed, i % 5 == 0, NULL, 0), 0);
                    if (++tells == stop_after)
                        copy = reload(orig);
                    if (was_last)
                        break;
                }
            }
            cr_assert_not_null(copy, "%s: run ended before %d tells", names[p], stop_after);
            struct transcript a = {0}, b = {0};
            run_recorded(orig, fails_sometimes, &a);
            run_recorded(copy, fails_sometimes, &b);
            assert_same(&a, &b);
            struct ga_stats sa, sb;
            ga_stats(orig, &sa);
            ga_stats(copy, &sb);
            cr_assert_eq(sa.generation, sb.generation);
            cr_assert_eq(sa.meshes, sb.meshes);
            cr_assert_eq(sa.external, sb.external);
            cr_assert_eq(sa.clones, sb.clones);
            cr_assert_eq(sa.failures, sb.failures);
            cr_assert_eq(sa.history, sb.history);
            free(a.v);
            free(b.v);
            ga_free(orig);
            ga_free(copy);
        }
    }
}

Test(state, tournament_runs_resume_too)
{
    struct ga_config cfg;
    ga_config_preset("medium", &cfg);
    cfg.selection = GA_TOURNAMENT;
    cfg.tournament_size = 3;
    struct ga *orig = make(NULL, 99, &cfg);
    tell_generation(orig, bowl_ok);
    tell_generation(orig, bowl_ok);
    struct ga *copy = reload(orig);
    struct transcript a = {0}, b = {0};
    run_recorded(orig, bowl_ok, &a);
    run_recorded(copy, bowl_ok, &b);
    assert_same(&a, &b);
    free(a.v);
    free(b.v);
    ga_free(orig);
    ga_free(copy);
}

static struct ga *load_text(const char *text, char *err, size_t errlen)
{
    json_error_t jerr;
    json_t *j = json_loads(text, 0, &jerr);
    cr_assert_not_null(j, "%s", jerr.text);
    struct ga *ga = ga_from_json(j, err, errlen);
    json_decref(j);
    return ga;
}

/* Replaces the first occurrence of `from` in the serialized state with `to`. */
static struct ga *load_tampered(const struct ga *ga, const char *from, const char *to,
                                char *err, size_t errlen)
{
    json_t *st = ga_to_json(ga);
    char *text = json_dumps(st, JSON_COMPACT);
    json_decref(st);
    char *at = strstr(text, from);
    cr_assert_not_null(at, "%s not in state", from);
    size_t len = strlen(text) - strlen(from) + strlen(to) + 1;
    char *out = malloc(len);
    size_t head = (size_t)(at - text);
    memcpy(out, text, head);
    strcpy(out + head, to);
    strcat(out, at + strlen(from));
    struct ga *loaded = load_text(out, err, errlen);
    free(text);
    free(out);
    return loaded;
}

Test(state, bad_states_are_rejected_with_a_message)
{
    char err[256];
    err[0] = '\0';
    cr_assert_null(load_text("{\"format\":\"other\"}", err, sizeof err));
    cr_assert_neq(err[0], '\0');
    cr_assert_null(load_text("[1,2]", err, sizeof err));

    struct ga *ga = make("fast", 12, NULL);
    tell_generation(ga, bowl_ok);
    struct ga *bad;
    /* each tampering must be caught */
    bad = load_tampered(ga, "\"genes\":\"", "\"genes\":\"2", err, sizeof err);
    cr_assert_null(bad);
    cr_assert_not_null(strstr(err, "genes"), "%s", err);
    bad = load_tampered(ga, "\"type\":\"real\"", "\"type\":\"complex\"", err, sizeof err);
    cr_assert_null(bad);
    bad = load_tampered(ga, "\"selection\":\"roulette\"", "\"selection\":\"lottery\"", err,
                        sizeof err);
    cr_assert_null(bad);
    bad = load_tampered(ga, "\"mutation\":", "\"mutation\":7,\"x\":", err, sizeof err);
    cr_assert_null(bad, "mutation 7 must be rejected");
    bad = load_tampered(ga, "\"rng\":[\"", "\"rng\":[\"zz", err, sizeof err);
    cr_assert_null(bad);
    bad = load_tampered(ga, "\"version\":1", "\"version\":2", err, sizeof err);
    cr_assert_null(bad);
    bad = load_tampered(ga, "\"history\":[", "\"history\":[{\"values\":[9,0,0,0],\"score\":1},",
                        err, sizeof err);
    cr_assert_null(bad, "a value outside the space must be rejected");
    cr_assert_not_null(strstr(err, "history[0]"), "%s", err);
    /* untampered, it loads */
    bad = load_tampered(ga, "\"format\"", "\"format\"", err, sizeof err);
    cr_assert_not_null(bad, "%s", err);
    ga_free(bad);
    ga_free(ga);
}

/* A head with fewer or more entries than it counts, or entries beside a whole state, is an
 * error naming the count, never a shorter or longer history. */
Test(state, a_head_with_entries_missing_or_extra_is_refused)
{
    char err[256];
    struct ga *ga = make("fast", 12, NULL);
    tell_generation(ga, bowl_ok);
    tell_generation(ga, bowl_ok);
    size_t n = ga_history_length(ga);
    cr_assert_gt(n, 20u);
    json_t *head = ga_to_json_head(ga), *whole = ga_to_json(ga);
    json_t *all = history_entries(ga, 0, n), *shrunk = history_entries(ga, 0, n - 1);
    json_t *more = history_entries(ga, 0, n);
    cr_assert_eq(json_array_append_new(more, ga_history_json(ga, 0)), 0);

    struct ga *back = ga_from_json_history(head, all, err, sizeof err);
    cr_assert_not_null(back, "%s", err);
    ga_free(back);
    err[0] = '\0';
    cr_assert_null(ga_from_json_history(head, shrunk, err, sizeof err));
    cr_assert_not_null(strstr(err, "entries"), "%s", err);
    cr_assert_null(ga_from_json_history(head, more, err, sizeof err));
    cr_assert_null(ga_from_json_history(head, NULL, err, sizeof err), "entries not given");
    cr_assert_null(ga_from_json(head, err, sizeof err));
    cr_assert_null(ga_from_json_history(whole, all, err, sizeof err), "entries twice");
    cr_assert_null(ga_history_json(ga, n), "no entry past the end");
    /* a whole state, as states were saved before their entries were stored apart */
    back = ga_from_json_history(whole, NULL, err, sizeof err);
    cr_assert_not_null(back, "%s", err);
    ga_free(back);
    json_t *none = json_array();
    back = ga_from_json_history(whole, none, err, sizeof err);
    cr_assert_not_null(back, "%s", err);
    ga_free(back);
    json_decref(none);
    json_decref(head);
    json_decref(whole);
    json_decref(all);
    json_decref(shrunk);
    json_decref(more);
    ga_free(ga);
}

/* What a checkpointing caller does at every generation boundary: append the entries it has
 * not saved, rewrite the saved ones that changed. The saved entries are then always the
 * whole state's history, an observation a candidate repeated included, and what each
 * boundary writes does not grow with the run. */
static void save_parts(const struct ga *ga, json_t *saved, size_t *changes_saved,
                       size_t *written)
{
    size_t n = ga_history_length(ga), nc, have = json_array_size(saved);
    const size_t *ch = ga_history_changes(ga, &nc);
    *written = 0;
    cr_assert_geq(n, have, "the history shrank");
    for (size_t c = *changes_saved; c < nc; c++) {
        if (ch[c] >= have)
            continue;
        cr_assert_eq(json_array_set_new(saved, ch[c], ga_history_json(ga, ch[c])), 0);
        ++*written;
    }
    *changes_saved = nc;
    for (size_t h = have; h < n; h++) {
        cr_assert_eq(json_array_append_new(saved, ga_history_json(ga, h)), 0);
        ++*written;
    }
}

Test(state, entries_saved_as_they_come_are_the_whole_history)
{
    static const char *names[] = {"fast", "guided"};
    for (int p = 0; p < 2; p++) {
        struct ga *ga = make(names[p], 4321, NULL);
        double seen[4] = {0.4, 7, 3, 1}, bad[4] = {0.1, 0, 0, 0}, other[4] = {0.2, 3, 1, 0};
        cr_assert_eq(ga_observe(ga, seen, 0.6, 0, NULL, 0), 0);
        cr_assert_eq(ga_observe(ga, bad, 0, 1, NULL, 0), 0);
        cr_assert_eq(ga_observe(ga, other, 2.5, 0, NULL, 0), 0);
        /* generation 1 repeats two observations: they become this run's own */
        cr_assert_eq(ga_seed_design(ga, seen, NULL, 0), 0);
        cr_assert_eq(ga_seed_design(ga, bad, NULL, 0), 0);
        json_t *saved = json_array();
        size_t changes_saved = 0, written, most = 0, gens = 0, changed;
        save_parts(ga, saved, &changes_saved, &written); /* before the first ask */
        cr_assert_eq(written, 3u);
        while (ga_done(ga) == GA_RUNNING) {
            tell_generation(ga, bowl_ok);
            save_parts(ga, saved, &changes_saved, &written);
            if (written > most)
                most = written;
            gens++;
        }
        ga_history_changes(ga, &changed);
        cr_assert_eq(changed, 2u, "%s: the two repeated observations changed", names[p]);
        json_t *whole = ga_to_json(ga);
        cr_assert(json_equal(saved, json_object_get(whole, "history")),
                  "%s: the saved entries are not the history", names[p]);
        cr_assert_gt(gens, 2u);
        struct ga_config cfg;
        ga_config_preset(names[p], &cfg);
        size_t gen_max = cfg.initial_population > cfg.population ? cfg.initial_population
                                                                 : cfg.population;
        cr_assert_leq(most, gen_max + 2, "%s: a boundary wrote %zu entries", names[p], most);
        json_decref(whole);
        json_decref(saved);
        ga_free(ga);
    }
}

/* ---- beyond the paper ---- */

/* A Latin hypercube: 20 individuals over a 256-level gene put exactly one gene in each of
 * the 20 strata [floor(i * 256 / 20), floor((i + 1) * 256 / 20)), for every variable. */
Test(extras, stratified_first_generation_covers_every_stratum)
{
    static const struct ga_var vars[] = {
        {"a", GA_REAL, 0, 1, 0, 8}, {"b", GA_REAL, -3, 3, 0, 8}, {"c", GA_INT, 0, 255, 0, 8}};
    static const struct ga_space sp = {vars, 3};
    for (int stratified = 0; stratified <= 1; stratified++) {
        struct ga_config cfg;
        ga_config_preset("fast", &cfg);
        cfg.stratified = stratified;
        int all_covered = 1;
        for (uint64_t seed = 0; seed < 5; seed++) {
            struct ga *ga = ga_new(&sp, &cfg, seed, NULL, 0);
            const struct ga_candidate *c;
            size_t n;
            ga_ask(ga, &c, &n);
            cr_assert_eq(n, 20u);
            for (size_t k = 0; k < 3; k++) {
                int count[20] = {0};
                for (size_t i = 0; i < n; i++) {
                    uint32_t g;
                    cr_assert_eq(ga_codec_encode(&vars[k], c[i].values[k], &g), 0);
                    /* g is in stratum i when floor(i * 256 / 20) <= g, largest such i */
                    count[(20 * (g + 1) - 1) / 256]++;
                }
                for (int st = 0; st < 20; st++) {
                    if (stratified)
                        cr_assert_eq(count[st], 1, "seed %d var %zu stratum %d: %d",
                                     (int)seed, k, st, count[st]);
                    all_covered &= count[st] == 1;
                }
            }
            ga_free(ga);
        }
        if (!stratified)
            cr_assert(!all_covered, "independent draws clump (this test must tell them apart)");
    }
}

/* Clone retries turn most would-be clones of the low-mutation presets into new neighbours:
 * over the same generations, more distinct meshes and fewer clones. */
Test(extras, clone_retries_replace_clones_with_neighbours)
{
    struct ga_stats st[2];
    for (int r = 0; r < 2; r++) {
        struct ga_config cfg;
        ga_config_preset("fast", &cfg);
        cfg.converge_n = 0;
        cfg.max_iterations = 0;
        cfg.max_generations = 10;
        cfg.clone_retries = r ? 8 : 0;
        struct ga *ga = make(NULL, 17, &cfg);
        run(ga, bowl_ok);
        ga_stats(ga, &st[r]);
        cr_assert_eq(ga_done(ga), GA_MAX_GENERATIONS);
        ga_free(ga);
    }
    cr_assert_gt(st[1].meshes, st[0].meshes + 20, "meshes %zu vs %zu", st[1].meshes,
                 st[0].meshes);
    cr_assert_lt(st[1].clones, st[0].clones / 2, "clones %zu vs %zu", st[1].clones,
                 st[0].clones);
    cr_assert_eq(st[1].meshes, st[1].history);
}

/* ---- beyond the paper: budget cut, distinct meshes, observations, guided breeding ---- */

/* Medium breeds 20 per generation after 40: 40 + 20 + 20 would be 80, a fourth generation
 * 100. With clones in the mix the counts are uneven; whatever they are, a budget that does
 * not fall on a generation boundary is met exactly and the GA says why it stopped. */
Test(stop, budget_cuts_the_last_generation)
{
    for (size_t budget = 41; budget < 100; budget += 13) {
        struct ga_config cfg;
        ga_config_preset("medium", &cfg);
        cfg.converge_n = 0;
        cfg.max_iterations = budget;
        struct ga *ga = make(NULL, 5, &cfg);
        size_t asked_new = 0;
        while (ga_done(ga) == GA_RUNNING) {
            const struct ga_candidate *c;
            size_t n;
            ga_ask(ga, &c, &n);
            for (size_t i = 0; i < n; i++)
                asked_new += c[i].clone == GA_CLONE_NONE;
            tell_generation(ga, bowl_ok);
        }
        struct ga_stats st;
        ga_stats(ga, &st);
        cr_assert_eq(ga_done(ga), GA_MAX_ITERATIONS);
        cr_assert_eq(st.meshes, budget, "%zu meshes for a budget of %zu", st.meshes, budget);
        cr_assert_eq(asked_new, budget, "the GA asked for %zu new meshes", asked_new);
        ga_free(ga);
    }
}

/* Tells every untold candidate with the same mesh hash: one mesh, however many sets. */
static void tell_generation_mesh(struct ga *ga, objective_fn *f, const char *sha)
{
    const struct ga_candidate *c;
    size_t n;
    char err[256];
    ga_ask(ga, &c, &n);
    size_t last = n;
    for (size_t i = 0; i < n; i++)
        if (!c[i].clone && !c[i].told)
            last = i;
    for (size_t i = 0; i <= last && i < n; i++) {
        if (c[i].clone || c[i].told)
            continue;
        int failed;
        double s = f(c[i].values, &failed);
        cr_assert_eq(ga_tell_mesh(ga, i, s, failed, 0, sha, err, sizeof err), 0, "%s", err);
    }
}

static double same_score(const double *v, int *failed)
{
    (void)v;
    *failed = 0;
    return 3.0;
}

Test(stop, convergence_counts_distinct_meshes)
{
    static const char one_mesh[] =
        "9f86d081884c7d659a2feaa0c55ad015a3bf4f1b2b0b822cd15d6c15b0f00a08";
    /* Every parameter set gave the same mesh: one score, not five, so not converged. */
    struct ga *ga = make("fast", 4, NULL);
    tell_generation_mesh(ga, same_score, one_mesh);
    cr_assert_eq(ga_done(ga), GA_RUNNING, "stopped: %s", ga_stop_name(ga_done(ga)));
    ga_free(ga);
    /* Without mesh identity the same scores are five distinct sets: converged at once. */
    ga = make("fast", 4, NULL);
    tell_generation_mesh(ga, same_score, NULL);
    cr_assert_eq(ga_done(ga), GA_CONVERGED);
    ga_free(ga);
    /* A malformed hash is refused with the candidate named, and nothing is told. */
    ga = make("fast", 4, NULL);
    const struct ga_candidate *c;
    size_t n;
    char err[256] = "";
    ga_ask(ga, &c, &n);
    cr_assert_eq(ga_tell_mesh(ga, 0, 1.0, 0, 0, "ABCDEF", err, sizeof err), GA_EINVAL);
    cr_assert(strstr(err, "candidate 0") && strstr(err, "sha256"), "%s", err);
    cr_assert_eq(ga_tell_mesh(ga, 0, 1.0, 0, 0, one_mesh, NULL, 0), 0, "still untold");
    ga_free(ga);
}

/* An observation is known (a candidate repeating it is a history clone with its score) but
 * is not a mesh of this job, not its best and not in its convergence test. */
Test(observe, observations_are_clones_not_meshes)
{
    char err[256] = "";
    struct ga *ga = make("fast", 9, NULL);
    double seen[4] = {0.4, 7, 3, 1}, failed_one[4] = {0.1, 0, 0, 0}, never[4] = {0.2, 1, 1, 0};
    cr_assert_eq(ga_observe(ga, seen, 0.25, 0, err, sizeof err), 0, "%s", err);
    cr_assert_eq(ga_observe(ga, failed_one, 0, 1, err, sizeof err), 0, "%s", err);
    cr_assert_eq(ga_observe(ga, never, 0.01, 0, err, sizeof err), 0, "%s", err);
    cr_assert_eq(ga_observe(ga, seen, 99, 0, NULL, 0), 0, "a repeat keeps the first");
    cr_assert_eq(ga_best(ga, NULL, NULL), GA_ENOENT, "an observation is not this job's result");
    /* bad input is named */
    double out_of_range[4] = {0.9, 7, 3, 1};
    cr_assert_eq(ga_observe(ga, out_of_range, 1, 0, err, sizeof err), GA_EINVAL);
    cr_assert(strstr(err, "\"size\""), "%s", err);
    cr_assert_eq(ga_observe(ga, seen, NAN, 0, err, sizeof err), GA_EINVAL);

    /* a seeded design equal to an observation is a clone with the observed score */
    cr_assert_eq(ga_seed_design(ga, seen, err, sizeof err), 0, "%s", err);
    cr_assert_eq(ga_seed_design(ga, failed_one, err, sizeof err), 0, "%s", err);
    const struct ga_candidate *c;
    size_t n;
    ga_ask(ga, &c, &n);
    cr_assert_eq(c[0].clone, GA_CLONE_HISTORY);
    cr_assert_eq(c[0].score, 0.25);
    cr_assert_eq(c[1].clone, GA_CLONE_HISTORY);
    cr_assert(c[1].failed);
    cr_assert_eq(ga_observe(ga, seen, 1, 0, err, sizeof err), GA_ESTATE, "only before asking");

    tell_generation(ga, bowl_ok);
    struct ga_stats st;
    ga_stats(ga, &st);
    cr_assert_eq(st.observed, 3u);
    cr_assert_eq(st.meshes, 18u, "20 individuals, 2 of them known: %zu", st.meshes);
    cr_assert_eq(st.failures, 1u, "the repeated failure is this job's, the others are not");
    double best, values[4];
    cr_assert_eq(ga_best(ga, values, &best), 0);
    /* bowl() is at least 0.5: the repeated observation (0.25) is the best; the unrepeated
     * one (0.01) is not this job's */
    cr_assert_eq(best, 0.25);
    cr_assert_eq(values[0], 0.4);
    ga_free(ga);
}

/* A budget-sized run of the guided preset, told bowl() plus a failure region. */
static double bowl_with_holes(const double *v, int *failed)
{
    *failed = v[2] == 4 || (v[0] > 0.6 && v[3] == 0);
    return bowl(v);
}

/* The guided preset with the GP's picks found one way or the other. */
static struct ga *make_acquired(uint64_t seed, enum ga_acquisition acquisition)
{
    struct ga_config cfg = guided_config();
    cfg.acquisition = acquisition;
    return make(NULL, seed, &cfg);
}

Test(guided, same_seed_same_run_and_budget_exact)
{
    struct transcript a = {0}, b = {0}, d = {0};
    struct ga *x = make("guided", 77, NULL), *y = make("guided", 77, NULL);
    struct ga *z = make("guided", 78, NULL);
    run_recorded(x, bowl_with_holes, &a);
    run_recorded(y, bowl_with_holes, &b);
    run_recorded(z, bowl_with_holes, &d);
    assert_same(&a, &b);
    cr_assert(a.n != d.n || memcmp(a.v, d.v, a.n * sizeof(double)) != 0,
              "another seed must give another run");
    struct ga_stats st;
    ga_stats(x, &st);
    cr_assert_eq(ga_done(x), GA_MAX_ITERATIONS);
    cr_assert_eq(st.meshes, 90u);
    cr_assert_gt(st.failures, 0u, "the failure region was visited");
    double best;
    int failed;
    cr_assert_eq(ga_best(x, NULL, &best), 0);
    cr_assert_lt(best, 2.0);
    (void)failed;
    ga_free(x);
    ga_free(y);
    ga_free(z);
    free(a.v);
    free(b.v);
    free(d.v);
}

/* Tell order must not matter: the model is fitted on the set of evaluations. */
Test(guided, tell_order_does_not_matter)
{
    struct ga *fwd = make("guided", 3, NULL), *rev = make("guided", 3, NULL);
    for (int g = 0; g < 8; g++) {
        const struct ga_candidate *c;
        size_t n;
        ga_ask(fwd, &c, &n);
        tell_generation(fwd, bowl_with_holes);
        ga_ask(rev, &c, &n);
        for (size_t i = n; i-- > 0;) {
            if (c[i].clone || c[i].told)
                continue;
            int failed;
            double s = bowl_with_holes(c[i].values, &failed);
            size_t untold = 0;
            for (size_t j = 0; j < n; j++)
                untold += !c[j].clone && !c[j].told;
            cr_assert_eq(ga_tell(rev, i, s, failed, 0, NULL, 0), 0);
            if (untold == 1)
                break;
        }
        const struct ga_candidate *cf, *cr;
        size_t nf, nr;
        ga_ask(fwd, &cf, &nf);
        ga_ask(rev, &cr, &nr);
        cr_assert_eq(nf, nr);
        for (size_t i = 0; i < nf; i++)
            cr_assert_eq(memcmp(cf[i].values, cr[i].values, 4 * sizeof(double)), 0,
                         "generation %d candidate %zu differs", g + 2, i);
    }
    ga_free(fwd);
    ga_free(rev);
}

static double median_of(double *v, size_t n)
{
    for (size_t i = 1; i < n; i++)
        for (size_t j = i; j > 0 && v[j - 1] > v[j]; j--) {
            double t = v[j];
            v[j] = v[j - 1];
            v[j - 1] = t;
        }
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* Uniform random search over the same encoded space, the same budget, as a baseline. */
static double random_best(uint64_t seed, size_t budget, objective_fn *f)
{
    struct ga_rng rng;
    uint8_t genes[64];
    double v[4], best = INFINITY;
    size_t nbits = 8 + 4 + 8 + 8;
    ga_rng_seed(&rng, seed);
    for (size_t e = 0; e < budget; e++) {
        for (size_t b = 0; b < nbits; b++)
            genes[b] = (uint8_t)(ga_rng_next(&rng) >> 63);
        ga_codec_decode_all(&mixed, genes, v);
        int failed;
        double s = f(v, &failed);
        if (!failed && s < best)
            best = s;
    }
    return best;
}

/* At equal budgets over a fixed set of seeds, the guided preset's median best is well below
 * random search's, and below the paper's fast preset's. */
Test(guided, beats_random_search_at_equal_budget)
{
    enum { NSEEDS = 15 };
    double g[NSEEDS], r[NSEEDS], f[NSEEDS];
    for (size_t budget = 50; budget <= 90; budget += 40) {
        for (int s = 0; s < NSEEDS; s++) {
            struct ga_config cfg;
            ga_config_preset("guided", &cfg);
            cfg.max_iterations = budget;
            struct ga *ga = make(NULL, 1000 + (uint64_t)s, &cfg);
            run(ga, bowl_with_holes);
            cr_assert_eq(ga_best(ga, NULL, &g[s]), 0);
            ga_free(ga);
            ga_config_preset("fast", &cfg);
            cfg.max_iterations = budget;
            cfg.converge_n = 0;
            ga = make(NULL, 1000 + (uint64_t)s, &cfg);
            run(ga, bowl_with_holes);
            cr_assert_eq(ga_best(ga, NULL, &f[s]), 0);
            ga_free(ga);
            r[s] = random_best(1000 + (uint64_t)s, budget, bowl_with_holes);
        }
        double mg = median_of(g, NSEEDS), mr = median_of(r, NSEEDS), mf = median_of(f, NSEEDS);
        cr_log_info("budget %zu: guided %.4f fast %.4f random %.4f", budget, mg, mf, mr);
        /* bowl's minimum is 0.5: compare the excess over it */
        cr_assert_lt(mg - 0.5, 0.7 * (mr - 0.5), "budget %zu: guided %g, random %g", budget,
                     mg, mr);
        cr_assert_lt(mg, mf, "budget %zu: guided %g, fast %g", budget, mg, mf);
    }
}

/* A guided generation 1 covers every pair of values of two categorical or bool variables
 * that its size allows: the seeded design and 9 more give all 5 x 2 (algorithm,
 * recombine) pairs, every seed. Independent strata leave some out on most seeds. */
Test(guided, first_generation_covers_every_pair)
{
    const double defaults[4] = {0.4, 3, 2, 0};
    for (uint64_t seed = 1; seed <= 20; seed++) {
        struct ga *ga = make("guided", seed, NULL);
        const struct ga_candidate *c;
        size_t n;
        int seen[5][2] = {{0}};
        cr_assert_eq(ga_seed_design(ga, defaults, NULL, 0), 0);
        ga_ask(ga, &c, &n);
        cr_assert_eq(n, 10u);
        for (size_t i = 0; i < n; i++)
            seen[(int)c[i].values[2]][(int)c[i].values[3]]++;
        for (int a = 0; a < 5; a++)
            for (int r = 0; r < 2; r++)
                cr_assert_eq(seen[a][r], 1, "seed %llu: (algorithm %d, recombine %d) %d times",
                             (unsigned long long)seed, a, r, seen[a][r]);
        ga_free(ga);
    }
}

/* The second pick of a guided generation is local: the incumbent best with one categorical
 * or bool changed (its sweep) while such a design is left untried, else one of its
 * neighbours. With the climbed acquisition the GP's bound then climbs from there. */
Test(guided, second_pick_sweeps_the_incumbent)
{
    size_t sweeps = 0, gens = 0;
    for (uint64_t seed = 1; seed <= 10; seed++) {
        struct ga *ga = make_acquired(seed, GA_ACQUISITION_POOL);
        tell_generation(ga, bowl_ok);
        for (int g = 0; g < 4; g++, gens++) {
            double best[4];
            const struct ga_candidate *c;
            size_t n, changed = 0, which = 0;
            cr_assert_eq(ga_best(ga, best, NULL), 0);
            ga_ask(ga, &c, &n);
            cr_assert_eq(n, 4u);
            for (size_t k = 0; k < 4; k++)
                if (c[1].values[k] != best[k])
                    changed++, which = k;
            cr_assert(changed == 1 || changed == 2, "seed %llu generation %d: %zu changed",
                      (unsigned long long)seed, g + 2, changed);
            sweeps += changed == 1 && which >= 2; /* algorithm or recombine alone */
            tell_generation(ga, bowl_ok);
        }
        ga_free(ga);
    }
    /* once the sweep of an incumbent is used up (or taken by another pick), a neighbour
     * with one or two variables moved stands in */
    cr_assert_geq(sweeps, gens / 2, "%zu sweeps in %zu generations", sweeps, gens);
}

/* The exploitation schedule: the last pick of a guided generation explores (a uniform
 * design, ranked by the model) while fewer than twice generation 1's size (20) were meshed,
 * then it is local like the second: the incumbent's sweep or a neighbour. */
Test(guided, last_pick_turns_local_after_twice_generation_1)
{
    size_t early = 0, far = 0;
    for (uint64_t seed = 1; seed <= 10; seed++) {
        struct ga *ga = make_acquired(seed, GA_ACQUISITION_POOL);
        tell_generation(ga, bowl_ok);
        for (int g = 2; g <= 12; g++) {
            double best[4];
            const struct ga_candidate *c;
            size_t n, changed = 0;
            struct ga_stats st;
            ga_stats(ga, &st);
            cr_assert_eq(ga_best(ga, best, NULL), 0);
            ga_ask(ga, &c, &n);
            cr_assert_eq(n, 4u);
            for (size_t k = 0; k < 4; k++)
                changed += c[3].values[k] != best[k];
            if (st.meshes < 20) {
                early++;
                far += changed >= 3;
            } else {
                cr_assert(changed == 1 || changed == 2,
                          "seed %llu generation %d (%zu meshes): %zu changed",
                          (unsigned long long)seed, g, st.meshes, changed);
            }
            tell_generation(ga, bowl_ok);
        }
        ga_free(ga);
    }
    cr_assert_geq(far, early / 2, "early last picks far from the incumbent: %zu of %zu", far,
                  early);
}

/* Observations train the model from generation 1: with good observations near the optimum,
 * generation 1 already lands closer to it than without them. */
Test(guided, observations_train_generation_1)
{
    double with_sum = 0, without_sum = 0;
    for (uint64_t seed = 0; seed < 10; seed++) {
        struct ga *a = make("guided", seed, NULL), *b = make("guided", seed, NULL);
        struct ga_rng rng;
        ga_rng_seed(&rng, 99 + seed);
        for (int k = 0; k < 30; k++) {
            double v[4] = {0.1 + 0.6 * ga_rng_uniform(&rng), (double)ga_rng_below(&rng, 11),
                           (double)ga_rng_below(&rng, 5), (double)ga_rng_below(&rng, 2)};
            int failed;
            double s = bowl_with_holes(v, &failed);
            cr_assert_eq(ga_observe(a, v, s, failed, NULL, 0), 0);
        }
        const struct ga_candidate *c;
        size_t n;
        ga_ask(a, &c, &n);
        for (size_t i = 0; i < n; i++) {
            int failed;
            double s = bowl_with_holes(c[i].values, &failed);
            with_sum += failed ? 10 : s;
        }
        ga_ask(b, &c, &n);
        for (size_t i = 0; i < n; i++) {
            int failed;
            double s = bowl_with_holes(c[i].values, &failed);
            without_sum += failed ? 10 : s;
        }
        struct ga_stats st;
        ga_stats(a, &st);
        cr_assert_eq(st.meshes, 0u);
        cr_assert_eq(st.observed, 30u);
        ga_free(a);
        ga_free(b);
    }
    cr_assert_lt(with_sum, 0.8 * without_sum, "generation 1 with observations %g, without %g",
                 with_sum, without_sum);
}

/* ---- the model of guided breeding (ga/model.c) ---- */

static const struct ga_var line_vars[] = {
    {"x", GA_REAL, 0, 10, 0, 0},
    {"kind", GA_CATEGORICAL, 0, 0, 3, 0},
};

/* Ten evaluations of (x - 2)^2 + kind: the model ranks a design near the best above one far
 * from it, and does not care in which order the evaluations came. */
Test(model, ranks_near_the_good_evaluations_whatever_their_order)
{
    double values[20], score[10], rvalues[20], rscore[10];
    uint8_t failed[10] = {0}, rfailed[10] = {0};
    for (int i = 0; i < 10; i++) {
        values[2 * i] = i;
        values[2 * i + 1] = i % 3;
        score[i] = (i - 2.0) * (i - 2.0) + i % 3;
        /* the same evaluations, reversed */
        rvalues[2 * (9 - i)] = values[2 * i];
        rvalues[2 * (9 - i) + 1] = values[2 * i + 1];
        rscore[9 - i] = score[i];
    }
    struct ga_model m = {0}, r = {0};
    cr_assert_eq(ga_model_fit(&m, line_vars, 2, values, score, failed, NULL, NULL, 10, 0), 0);
    cr_assert_eq(ga_model_fit(&r, line_vars, 2, rvalues, rscore, rfailed, NULL, NULL, 10, 0),
                 0);
    double near[2] = {2.2, 2}, far[2] = {8.5, 2};
    cr_assert_gt(ga_model_rank(&m, near), ga_model_rank(&m, far));
    cr_assert_eq(ga_model_rank(&m, near), ga_model_rank(&r, near), "order changed the model");
    cr_assert_eq(ga_model_rank(&m, far), ga_model_rank(&r, far));
    ga_model_free(&m);
    ga_model_free(&r);
}

/* A failure next to a good design pulls the rank down there: failures teach where not to
 * go. And with nothing successful there is no model. */
Test(model, failures_lower_the_rank_where_they_happened)
{
    double values[8] = {2, 0, 3, 0, 7, 0, 2.6, 0}, score[4] = {1, 2, 5, 0};
    uint8_t ok[4] = {0, 0, 0, 0}, fail[4] = {0, 0, 0, 1};
    struct ga_model a = {0}, b = {0};
    cr_assert_eq(ga_model_fit(&a, line_vars, 2, values, score, ok, NULL, NULL, 3, 0), 0);
    cr_assert_eq(ga_model_fit(&b, line_vars, 2, values, score, fail, NULL, NULL, 4, 0), 0);
    double there[2] = {2.6, 0};
    cr_assert_lt(ga_model_rank(&b, there), ga_model_rank(&a, there));
    ga_model_free(&a);
    ga_model_free(&b);
    uint8_t all[2] = {1, 1};
    struct ga_model c = {0};
    cr_assert_eq(ga_model_fit(&c, line_vars, 2, values, score, all, NULL, NULL, 2, 0), GA_ENOENT);
    ga_model_free(&c);
}

/* Two parameter sets that gave the same mesh are one good evaluation, not two: the copy
 * joins the bad group, so the rank at the copy drops. 12 successes: a good group of 2. */
Test(model, a_repeated_mesh_is_not_good_twice)
{
    double values[24], score[12];
    uint8_t failed[12] = {0}, mesh[12 * 32] = {0}, has[12];
    for (int i = 0; i < 12; i++) {
        values[2 * i] = i < 2 ? 2 + 3.0 * i : 0.5 + 0.8 * i; /* 2 and 5 share a mesh */
        values[2 * i + 1] = 0;
        score[i] = i < 2 ? 1 : 2 + i;
        has[i] = 1;
        mesh[i * 32] = (uint8_t)(i < 2 ? 0 : i);
    }
    struct ga_model with = {0}, without = {0};
    cr_assert_eq(ga_model_fit(&with, line_vars, 2, values, score, failed, mesh, has, 12, 0), 0);
    cr_assert_eq(ga_model_fit(&without, line_vars, 2, values, score, failed, NULL, NULL, 12, 0),
                 0);
    double copy[2] = {5, 0};
    cr_assert_lt(ga_model_rank(&with, copy), ga_model_rank(&without, copy) - 0.1,
                 "with mesh identity %g, without %g", ga_model_rank(&with, copy),
                 ga_model_rank(&without, copy));
    ga_model_free(&with);
    ga_model_free(&without);
}

/* ---- the Gaussian-process ranking (ga/gp.c) ---- */

/* Twelve designs on the line, a smooth score with its best at x = 4 in kind 1. */
static void gp_line(double *values, double *score, uint8_t *failed)
{
    for (int i = 0; i < 12; i++) {
        values[2 * i] = 0.4 + 0.8 * i;
        values[2 * i + 1] = i % 3;
        score[i] = (values[2 * i] - 4) * (values[2 * i] - 4) + (i % 3 == 1 ? 0 : 3);
        failed[i] = 0;
    }
}

/* The posterior mean at the training points is in the order of their scores (it follows
 * them, the noise fitted is small), and the uncertainty there is far below the uncertainty
 * at an untried design. */
Test(gp, posterior_interpolates_the_training_points)
{
    double values[24], score[12];
    uint8_t failed[12];
    gp_line(values, score, failed);
    struct ga_gp g = {0};
    cr_assert_eq(ga_gp_fit(&g, line_vars, 2, values, score, failed, 12, 0), 0);
    double mean[12], sd[12], fm, fsd, far[2] = {9.9, 2};
    for (int i = 0; i < 12; i++)
        ga_gp_predict(&g, &values[2 * i], &mean[i], &sd[i]);
    ga_gp_predict(&g, far, &fm, &fsd);
    for (int i = 0; i < 12; i++) {
        for (int j = 0; j < 12; j++)
            if (score[i] < score[j])
                cr_assert_lt(mean[i], mean[j], "points %d and %d: means %g, %g", i, j,
                             mean[i], mean[j]);
        cr_assert_lt(sd[i], 0.25 * fsd, "point %d: sd %g, untried %g", i, sd[i], fsd);
    }
    cr_assert_lt(g.noise, 0.05, "noise %g", g.noise);
    ga_gp_free(&g);
}

/* The confidence bound ranks a design where the model is certain and worse (the worst
 * training point) below the best training point and below an untried design far from both,
 * whose uncertainty is what a bound with GA_GP_KAPPA = 5 rewards. */
Test(gp, a_certain_worse_design_ranks_last)
{
    double values[24], score[12];
    uint8_t failed[12];
    gp_line(values, score, failed);
    struct ga_gp g = {0};
    cr_assert_eq(ga_gp_fit(&g, line_vars, 2, values, score, failed, 12, 0), 0);
    double worst[2] = {values[22], values[23]}, best[2] = {values[8], values[9]}; /* x 9.2, 4.0 */
    double untried[2] = {2.1, 2}, mw, sw, mb, sb;
    double rw = ga_gp_rank(&g, worst), rb = ga_gp_rank(&g, best), ru = ga_gp_rank(&g, untried);
    ga_gp_predict(&g, worst, &mw, &sw);
    ga_gp_predict(&g, best, &mb, &sb);
    cr_log_info("worst %g (mean %g sd %g), best %g (mean %g sd %g), untried %g", rw, mw, sw,
                rb, mb, sb, ru);
    cr_assert_lt(rw, rb - 1, "worst %g, best %g", rw, rb);
    cr_assert_lt(rw, ru, "worst %g, untried %g", rw, ru);
    cr_assert_lt(sw, 0.2 * sqrt(g.signal), "the model is certain at a training point");
    ga_gp_free(&g);
}

/* A pure function of the set of evaluations: reversed, the ranks are identical to the bit. */
Test(gp, fit_does_not_depend_on_the_order_of_evaluations)
{
    double values[24], score[12], rv[24], rs[12];
    uint8_t failed[12], rf[12];
    gp_line(values, score, failed);
    failed[5] = 1;
    for (int i = 0; i < 12; i++) {
        rv[2 * (11 - i)] = values[2 * i];
        rv[2 * (11 - i) + 1] = values[2 * i + 1];
        rs[11 - i] = score[i];
        rf[11 - i] = failed[i];
    }
    struct ga_gp a = {0}, b = {0};
    cr_assert_eq(ga_gp_fit(&a, line_vars, 2, values, score, failed, 12, 1), 0);
    cr_assert_eq(ga_gp_fit(&b, line_vars, 2, rv, rs, rf, 12, 1), 0);
    for (double x = 0.25; x < 10; x += 1.1) {
        double q[2] = {x, (double)((int)x % 3)};
        cr_assert_eq(ga_gp_rank(&a, q), ga_gp_rank(&b, q), "at %g", x);
    }
    double pick[2] = {4.4, 1};
    ga_gp_believe(&a, pick);
    ga_gp_believe(&b, pick);
    double q[2] = {4.6, 1};
    cr_assert_eq(ga_gp_rank(&a, q), ga_gp_rank(&b, q));
    ga_gp_free(&a);
    ga_gp_free(&b);
}

/* Failures teach: four failures at x > 7 rank that region below what the same four designs
 * told as good successes give, and the mean there is worse than at the best design; a
 * believed pick lowers the rank next to it. Fewer than two successes: no model. */
Test(gp, failures_and_believed_picks_lower_the_rank)
{
    double values[32], score[16], good[16];
    uint8_t failed[16], none_failed[16];
    gp_line(values, score, failed);
    for (int i = 12; i < 16; i++) {
        values[2 * i] = 7.3 + 0.6 * (i - 12);
        values[2 * i + 1] = 1;
        score[i] = 0;
        failed[i] = 1;
    }
    for (int i = 0; i < 16; i++) {
        good[i] = i < 12 ? score[i] : 0.5;
        none_failed[i] = 0;
    }
    struct ga_gp with = {0}, told_good = {0};
    cr_assert_eq(ga_gp_fit(&with, line_vars, 2, values, score, failed, 16, 1), 0);
    cr_assert_eq(ga_gp_fit(&told_good, line_vars, 2, values, good, none_failed, 16, 1), 0);
    double there[2] = {8.5, 1}, best[2] = {values[8], values[9]}, mt, st, mb, sb;
    cr_assert_lt(ga_gp_rank(&with, there), ga_gp_rank(&told_good, there) - 1,
                 "failed %g, good %g", ga_gp_rank(&with, there), ga_gp_rank(&told_good, there));
    ga_gp_predict(&with, there, &mt, &st);
    ga_gp_predict(&with, best, &mb, &sb);
    cr_assert_gt(mt, mb + 1, "mean among the failures %g, at the best %g", mt, mb);
    double near[2] = {5.0, 0}, before = ga_gp_rank(&with, near);
    ga_gp_believe(&with, near);
    cr_assert_lt(ga_gp_rank(&with, near), before);
    ga_gp_free(&with);
    ga_gp_free(&told_good);
    uint8_t one[2] = {0, 1};
    struct ga_gp none = {0};
    cr_assert_eq(ga_gp_fit(&none, line_vars, 2, values, score, one, 2, 0), GA_ENOENT);
    ga_gp_free(&none);
}

static struct ga *make_ranked(uint64_t seed, enum ga_surrogate surrogate)
{
    struct ga_config cfg = guided_config();
    cfg.surrogate = surrogate;
    return make(NULL, seed, &cfg);
}

static struct ga *make_gp(uint64_t seed)
{
    return make_ranked(seed, GA_SURROGATE_GP);
}

/* Same history, same picks: two runs of one seed are identical, another seed differs, and
 * the GP ranking picks differently from the Parzen one. */
Test(gp, guided_runs_are_deterministic)
{
    struct transcript a = {0}, b = {0}, d = {0}, p = {0};
    struct ga *x = make_gp(77), *y = make_gp(77), *z = make_gp(78);
    struct ga *parzen = make_ranked(77, GA_SURROGATE_PARZEN);
    run_recorded(x, bowl_with_holes, &a);
    run_recorded(y, bowl_with_holes, &b);
    run_recorded(z, bowl_with_holes, &d);
    run_recorded(parzen, bowl_with_holes, &p);
    assert_same(&a, &b);
    cr_assert(a.n != d.n || memcmp(a.v, d.v, a.n * sizeof(double)) != 0);
    cr_assert(a.n != p.n || memcmp(a.v, p.v, a.n * sizeof(double)) != 0,
              "the surrogate setting changed nothing");
    struct ga_stats st;
    ga_stats(x, &st);
    cr_assert_eq(st.meshes, 90u);
    double best;
    cr_assert_eq(ga_best(x, NULL, &best), 0);
    cr_assert_lt(best, 2.0);
    ga_free(x);
    ga_free(y);
    ga_free(z);
    ga_free(parzen);
    free(a.v);
    free(b.v);
    free(d.v);
    free(p.v);
}

/* Serializes a fresh GA of `seed` mid-run (after tells first, first + step, ... < end: mid-
 * generation and between generations) and restores it: the rest of both runs is identical, and
 * the state's config has `field` = `value`. */
static void assert_resumes_identically(struct ga *(*fresh)(uint64_t), uint64_t seed, int first,
                                       int end, int step, const char *field, const char *value)
{
    for (int stop_after = first; stop_after < end; stop_after += step) {
        struct ga *orig = fresh(seed), *copy = NULL;
        double defaults[4] = {0.333, 2, 1, 0};
        ga_seed_design(orig, defaults, NULL, 0);
        for (int tells = 0; !copy && ga_done(orig) == GA_RUNNING;) {
            const struct ga_candidate *c;
            size_t n, last = 0;
            ga_ask(orig, &c, &n);
            for (size_t i = 0; i < n; i++)
                if (!c[i].clone && !c[i].told)
                    last = i;
            for (size_t i = 0; i < n && !copy; i++) {
                if (c[i].clone || c[i].told)
                    continue;
                int failed;
                double s = fails_sometimes(c[i].values, &failed);
                cr_assert_eq(ga_tell(orig, i, s, failed, 0, NULL, 0), 0);
                if (++tells == stop_after)
                    copy = reload(orig);
                if (i == last)
                    break;
            }
        }
        cr_assert_not_null(copy);
        json_t *st = ga_to_json(copy);
        if (value) /* NULL: a setting that is not a string, checked by the caller */
            cr_assert_str_eq(json_string_value(json_object_get(json_object_get(st, "config"),
                                                               field)), value);
        json_decref(st);
        struct transcript a = {0}, b = {0};
        run_recorded(orig, fails_sometimes, &a);
        run_recorded(copy, fails_sometimes, &b);
        assert_same(&a, &b);
        free(a.v);
        free(b.v);
        ga_free(orig);
        ga_free(copy);
    }
}

/* A GA serialized mid-run (mid-generation and between generations) and restored picks the
 * same next candidates: the GP is refitted from the history, nothing of it is stored but the
 * setting, which the state keeps. */
Test(gp, resumed_run_picks_the_same_candidates)
{
    assert_resumes_identically(make_gp, 4321, 7, 60, 13, "surrogate", "gp");
}

/* Failures teach: a run on bowl_with_holes (a fifth of the categorical values fail, and a
 * corner of the reals) meshes far fewer failures after generation 1 than uniform sampling,
 * which fails about a quarter of the time. */
Test(gp, a_region_of_failures_is_not_picked)
{
    size_t total = 0;
    for (uint64_t seed = 1; seed <= 5; seed++) {
        struct ga *ga = make_gp(seed);
        size_t first = 0;
        for (int g = 0; ga_done(ga) == GA_RUNNING; g++) {
            struct ga_stats st;
            tell_generation(ga, bowl_with_holes);
            ga_stats(ga, &st);
            if (g == 0)
                first = st.failures;
            total += ga_done(ga) != GA_RUNNING ? st.failures - first : 0;
        }
        ga_free(ga);
    }
    cr_log_info("failures after generation 1: %zu of 400", total);
    cr_assert_lt(total, 400 / 8, "%zu failures in 400 guided meshes", total);
}

/* ---- the climbed acquisition ---- */

/* Every candidate lies in the space: reals and integers within their bounds, integers whole,
 * categoricals and bools a valid index. */
static void assert_in_space(const struct ga_candidate *c, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        for (size_t k = 0; k < mixed.nvars; k++) {
            const struct ga_var *v = &mixed_vars[k];
            double x = c[i].values[k];
            if (v->type == GA_REAL || v->type == GA_INT) {
                cr_assert(x >= v->min && x <= v->max, "%s = %g outside [%g, %g]", v->name, x,
                          v->min, v->max);
                if (v->type == GA_INT)
                    cr_assert_eq(x, round(x), "%s = %g is not an integer", v->name, x);
            } else {
                unsigned nv = v->type == GA_BOOL ? 2 : v->nvalues;
                cr_assert(x >= 0 && x < nv && x == floor(x), "%s = %g is not an index below %u",
                          v->name, x, nv);
            }
        }
    }
}

/* Same seed, same run; another seed another; the climb picks differently from the pool's
 * ranking; every candidate is in the space; the budget is met exactly and the run finds the
 * bowl's basin. */
Test(climb, runs_are_deterministic_and_stay_in_the_space)
{
    struct transcript a = {0}, b = {0}, d = {0}, p = {0};
    struct ga *x = make_acquired(77, GA_ACQUISITION_CLIMB);
    struct ga *y = make_acquired(77, GA_ACQUISITION_CLIMB);
    struct ga *z = make_acquired(78, GA_ACQUISITION_CLIMB);
    struct ga *pool = make_acquired(77, GA_ACQUISITION_POOL);
    run_recorded(y, bowl_with_holes, &b);
    run_recorded(z, bowl_with_holes, &d);
    run_recorded(pool, bowl_with_holes, &p);
    double best = run_recorded_check(x, bowl_with_holes, &a, assert_in_space);
    assert_same(&a, &b);
    cr_assert(a.n != d.n || memcmp(a.v, d.v, a.n * sizeof(double)) != 0,
              "another seed must give another run");
    cr_assert(a.n != p.n || memcmp(a.v, p.v, a.n * sizeof(double)) != 0,
              "the acquisition setting changed nothing");
    struct ga_stats st;
    ga_stats(x, &st);
    cr_assert_eq(st.meshes, 90u);
    cr_assert_lt(best, 1.0, "the bowl's minimum is 0.5, its basin's floor 0.5");
    ga_free(x);
    ga_free(y);
    ga_free(z);
    ga_free(pool);
    free(a.v);
    free(b.v);
    free(d.v);
    free(p.v);
}

static struct ga *make_climb(uint64_t seed)
{
    return make_acquired(seed, GA_ACQUISITION_CLIMB);
}

/* Serialized mid-generation and between generations and restored, a climbing GA picks the
 * same candidates: the climb is a function of the history and the fit, and the state keeps
 * the setting. */
Test(climb, resumed_run_climbs_to_the_same_candidates)
{
    assert_resumes_identically(make_climb, 2468, 5, 70, 16, "acquisition", "climb");
}

/* A state of orig (mid-run) with string setting `field` at `old_value` and then without it
 * (as written before the setting existed) resumes exactly as orig runs on; with `bad` it is
 * refused, naming the field. Frees orig. */
static void assert_old_state_runs_as_before(struct ga *orig, objective_fn *f, const char *field,
                                            const char *old_value, const char *bad)
{
    json_t *st = ga_to_json(orig);
    cr_assert_not_null(st);
    json_t *config = json_object_get(st, "config");
    cr_assert_str_eq(json_string_value(json_object_get(config, field)), old_value);
    json_object_del(config, field);
    char err[256] = "";
    struct ga *old = ga_from_json(st, err, sizeof err);
    cr_assert_not_null(old, "%s", err);
    struct transcript a = {0}, b = {0};
    run_recorded(orig, f, &a);
    run_recorded(old, f, &b);
    assert_same(&a, &b);
    json_object_set_new(config, field, json_string(bad));
    cr_assert_null(ga_from_json(st, err, sizeof err));
    cr_assert(strstr(err, field) != NULL, "%s", err);
    json_decref(st);
    free(a.v);
    free(b.v);
    ga_free(orig);
    ga_free(old);
}

/* A state written before the setting existed has no "acquisition": it resumes with the
 * pool's ranking, exactly as it ran before, and an unknown value is refused. */
Test(climb, a_state_without_the_setting_ranks_the_pool)
{
    struct ga *orig = make_acquired(1357, GA_ACQUISITION_POOL);
    for (int g = 0; g < 5; g++)
        tell_generation(orig, bowl_with_holes);
    assert_old_state_runs_as_before(orig, bowl_with_holes, "acquisition", "pool", "gradient");
}

/* ---- the endgame and the trust region ---- */

/* The guided preset with an endgame share and the trust region set. */
static struct ga *make_endgame(uint64_t seed, double endgame, int trust_region)
{
    struct ga_config cfg = guided_config();
    cfg.endgame = endgame;
    cfg.trust_region = trust_region;
    return make(NULL, seed, &cfg);
}

static struct ga *make_endgame_third(uint64_t seed)
{
    return make_endgame(seed, 0.33, 0);
}

static struct ga *make_trust(uint64_t seed)
{
    return make_endgame(seed, 0, 1);
}

/* Same seed, same run; the setting changes the run; the budget is met exactly; every
 * candidate is in the space. Likewise for the trust region. */
Test(endgame, runs_are_deterministic_and_the_settings_matter)
{
    struct ga *(*makers[])(uint64_t) = {make_endgame_third, make_trust};
    for (size_t m = 0; m < 2; m++) {
        struct transcript a = {0}, b = {0}, p = {0};
        struct ga *x = makers[m](77), *y = makers[m](77), *plain = make_endgame(77, 0, 0);
        run_recorded(y, bowl_with_holes, &b);
        run_recorded(plain, bowl_with_holes, &p);
        double best = run_recorded_check(x, bowl_with_holes, &a, assert_in_space);
        assert_same(&a, &b);
        cr_assert(a.n != p.n || memcmp(a.v, p.v, a.n * sizeof(double)) != 0,
                  "setting %zu changed nothing", m);
        struct ga_stats st;
        ga_stats(x, &st);
        cr_assert_eq(st.meshes, 90u);
        cr_assert_lt(best, 1.0);
        ga_free(x);
        ga_free(y);
        ga_free(plain);
        free(a.v);
        free(b.v);
        free(p.v);
    }
}

/* The k lowest successful scores of hs[0 .. nh) into top, the earliest on a tie. */
static void lowest_scores(const double *hs, size_t nh, size_t *top, size_t k)
{
    for (size_t t = 0; t < k; t++) {
        size_t b = SIZE_MAX;
        for (size_t h = 0; h < nh; h++) {
            int used = 0;
            for (size_t u = 0; u < t; u++)
                used |= top[u] == h;
            if (!used && hs[h] == hs[h] && (b == SIZE_MAX || hs[h] < hs[b]))
                b = h;
        }
        cr_assert_neq(b, SIZE_MAX);
        top[t] = b;
    }
}

/* Scores the new candidates of a generation with bowl_with_holes into hv and hs (NAN for a
 * failure), as the GA's history will hold them once told. */
static void score_new(const struct ga_candidate *c, size_t n, double hv[][4], double *hs,
                      size_t *nh)
{
    for (size_t i = 0; i < n; i++) {
        if (c[i].clone)
            continue;
        int failed;
        double s = bowl_with_holes(c[i].values, &failed);
        cr_assert_lt(*nh, 200u);
        memcpy(hv[*nh], c[i].values, sizeof hv[*nh]);
        hs[(*nh)++] = failed ? NAN : s;
    }
}

/* Before the last third of the budget the run is that without the endgame; from then on
 * every new candidate lies near one of the three best evaluations so far (its size within
 * 0.15 of the range, its smoothing within 1). */
Test(endgame, the_last_third_refines_the_best_evaluations)
{
    struct transcript a = {0}, p = {0};
    struct ga *ga = make_endgame(4242, 1.0 / 3, 0), *plain = make_endgame(4242, 0, 0);
    double hv[200][4], hs[200];
    size_t nh = 0, checked = 0;
    while (ga_done(ga) == GA_RUNNING) {
        const struct ga_candidate *c;
        size_t n;
        struct ga_stats st;
        ga_stats(ga, &st);
        ga_ask(ga, &c, &n);
        if (st.meshes < 60) {
            for (size_t i = 0; i < n; i++)
                for (size_t k = 0; k < 4; k++)
                    record(&a, c[i].values[k]);
        } else {
            size_t top[3];
            lowest_scores(hs, nh, top, 3);
            for (size_t i = 0; i < n; i++) {
                if (c[i].clone)
                    continue;
                int near = 0;
                for (size_t t = 0; t < 3; t++)
                    near |= fabs(c[i].values[0] - hv[top[t]][0]) <= 0.15 * 0.6 + 1e-12 &&
                            fabs(c[i].values[1] - hv[top[t]][1]) <= 1;
                cr_assert(near, "candidate %zu of the endgame (size %g, smoothing %g) is far "
                          "from the three best", i, c[i].values[0], c[i].values[1]);
                checked++;
            }
        }
        score_new(c, n, hv, hs, &nh);
        tell_generation(ga, bowl_with_holes);
    }
    cr_assert_geq(checked, 28u, "the endgame meshed %zu", checked);
    /* the same first 60 meshes without the endgame */
    for (size_t g = 0; p.n < a.n && ga_done(plain) == GA_RUNNING; g++) {
        const struct ga_candidate *c;
        size_t n;
        ga_ask(plain, &c, &n);
        for (size_t i = 0; i < n; i++)
            for (size_t k = 0; k < 4; k++)
                record(&p, c[i].values[k]);
        tell_generation(plain, bowl_with_holes);
    }
    assert_same(&a, &p);
    ga_free(ga);
    ga_free(plain);
    free(a.v);
    free(p.v);
}

/* Without a budget there is no endgame: the run is the one without it. */
Test(endgame, no_budget_no_endgame)
{
    struct ga_config cfg = guided_config();
    cfg.max_iterations = 0;
    cfg.max_generations = 25;
    struct ga *plain = make(NULL, 99, &cfg);
    cfg.endgame = 0.5;
    struct ga *ga = make(NULL, 99, &cfg);
    struct transcript a = {0}, b = {0};
    run_recorded(ga, bowl_with_holes, &a);
    run_recorded(plain, bowl_with_holes, &b);
    assert_same(&a, &b);
    ga_free(ga);
    ga_free(plain);
    free(a.v);
    free(b.v);
}

/* Serialized anywhere (before the endgame, at its start, inside it) and restored, the run
 * continues with the same candidates; the state keeps both settings. */
Test(endgame, resumed_run_continues_identically)
{
    assert_resumes_identically(make_endgame_third, 8642, 55, 90, 7, "endgame", NULL);
    assert_resumes_identically(make_trust, 8642, 13, 90, 19, "trust_region", NULL);
    struct ga *ga = make_endgame(1, 0.33, 1);
    json_t *st = ga_to_json(ga);
    json_t *config = json_object_get(st, "config");
    cr_assert_eq(json_real_value(json_object_get(config, "endgame")), 0.33);
    cr_assert(json_is_true(json_object_get(config, "trust_region")));
    json_decref(st);
    ga_free(ga);
}

/* A state written before the settings existed has neither: it resumes with both off,
 * exactly as it ran before; values out of range are refused, in a state and in ga_new. */
Test(endgame, a_state_without_the_settings_runs_as_before)
{
    struct ga *orig = make_endgame(1357, 0, 0);
    for (int g = 0; g < 5; g++)
        tell_generation(orig, bowl_with_holes);
    json_t *st = ga_to_json(orig);
    json_t *config = json_object_get(st, "config");
    cr_assert_eq(json_real_value(json_object_get(config, "endgame")), 0);
    cr_assert(json_is_false(json_object_get(config, "trust_region")));
    json_object_del(config, "endgame");
    json_object_del(config, "trust_region");
    char err[256] = "";
    struct ga *old = ga_from_json(st, err, sizeof err);
    cr_assert_not_null(old, "%s", err);
    struct transcript a = {0}, b = {0};
    run_recorded(orig, bowl_with_holes, &a);
    run_recorded(old, bowl_with_holes, &b);
    assert_same(&a, &b);
    json_object_set_new(config, "endgame", json_real(0.95));
    cr_assert_null(ga_from_json(st, err, sizeof err));
    cr_assert(strstr(err, "endgame") != NULL, "%s", err);
    json_object_set_new(config, "endgame", json_string("late"));
    cr_assert_null(ga_from_json(st, err, sizeof err));
    cr_assert(strstr(err, "endgame") != NULL, "%s", err);
    json_object_set_new(config, "endgame", json_real(0.2));
    json_object_set_new(config, "trust_region", json_integer(1));
    cr_assert_null(ga_from_json(st, err, sizeof err));
    cr_assert(strstr(err, "trust_region") != NULL, "%s", err);
    json_decref(st);
    struct ga_config cfg = guided_config();
    cfg.endgame = -0.1;
    cr_assert_null(ga_new(&mixed, &cfg, 1, err, sizeof err));
    cfg.endgame = NAN;
    cr_assert_null(ga_new(&mixed, &cfg, 1, err, sizeof err));
    cr_assert(strstr(err, "endgame") != NULL, "%s", err);
    free(a.v);
    free(b.v);
    ga_free(orig);
    ga_free(old);
}

/* ---- the explore pick among basins ---- */

/* 4 x 3 x 2 = 24 basins, more than generation 1 can try. */
static const struct ga_var basins_vars[] = {
    {"size", GA_REAL, 0.1, 0.7, 0, 0},
    {"algorithm", GA_CATEGORICAL, 0, 0, 4, 0},
    {"recombination", GA_CATEGORICAL, 0, 0, 3, 0},
    {"recombine", GA_BOOL, 0, 0, 0, 0},
};
static const struct ga_space basins_space = {basins_vars, 4};

/* Its best basin is one generation 1 rarely tries: algorithm 3, recombination 2, on. */
static double basins_score(const double *v, int *failed)
{
    double d = (v[0] - 0.4) * 10;
    *failed = 0;
    return 0.5 + d * d + (v[1] == 3 ? 0 : 1) + (v[2] == 2 ? 0 : 0.7) + (v[3] ? 0 : 0.5);
}

static struct ga *make_basins(uint64_t seed, enum ga_explore explore)
{
    struct ga_config cfg = guided_config();
    char err[256] = "";
    cfg.explore = explore;
    struct ga *ga = ga_new(&basins_space, &cfg, seed, err, sizeof err);
    cr_assert_not_null(ga, "ga_new: %s", err);
    return ga;
}

static struct ga *make_explore_basins(uint64_t seed)
{
    return make_basins(seed, GA_EXPLORE_BASINS);
}

/* While exploring (the first 20 meshes) the last pick of a generation goes to a basin no
 * evaluation has, at the incumbent's size; the run is deterministic and the setting changes
 * it. */
Test(explore, the_explore_pick_tries_a_new_basin_at_the_incumbents_sizes)
{
    for (uint64_t seed = 1; seed <= 4; seed++) {
        struct ga *ga = make_basins(seed, GA_EXPLORE_BASINS);
        double hv[40][4], hs[40];
        size_t nh = 0, checked = 0;
        while (ga_done(ga) == GA_RUNNING && nh < 30) {
            const struct ga_candidate *c;
            size_t n;
            struct ga_stats st;
            ga_stats(ga, &st);
            ga_ask(ga, &c, &n);
            if (st.generation > 1 && st.meshes < 20) {
                size_t inc = 0;
                for (size_t h = 1; h < nh; h++)
                    if (hs[h] < hs[inc])
                        inc = h;
                const double *v = c[n - 1].values;
                for (size_t h = 0; h < nh; h++)
                    cr_assert(!(hv[h][1] == v[1] && hv[h][2] == v[2] && hv[h][3] == v[3]),
                              "seed %llu: the explore pick repeats a basin",
                              (unsigned long long)seed);
                cr_assert_eq(v[0], hv[inc][0], "seed %llu: size %g, the incumbent's %g",
                             (unsigned long long)seed, v[0], hv[inc][0]);
                checked++;
            }
            for (size_t i = 0; i < n; i++) {
                if (c[i].clone)
                    continue;
                int failed;
                memcpy(hv[nh], c[i].values, sizeof hv[nh]);
                hs[nh++] = basins_score(c[i].values, &failed);
            }
            tell_generation(ga, basins_score);
        }
        cr_assert_geq(checked, 2u);
        ga_free(ga);
    }
    struct ga *x = make_basins(5, GA_EXPLORE_BASINS), *y = make_basins(5, GA_EXPLORE_BASINS);
    struct ga *uniform = make_basins(5, GA_EXPLORE_UNIFORM);
    assert_repeatable_and_changed_by(x, y, uniform, basins_score, "the explore setting");
    ga_free(x);
    ga_free(y);
    ga_free(uniform);
}

/* Serialized and restored while exploring and after, the run continues identically; a state
 * without "explore" (written before it existed) explores uniformly, as it ran; an unknown
 * value is refused. */
Test(explore, resumed_run_continues_and_old_states_explore_uniformly)
{
    assert_resumes_identically(make_explore_basins, 97531, 3, 40, 6, "explore", "basins");
    struct ga *orig = make_basins(2468, GA_EXPLORE_UNIFORM);
    tell_generation(orig, basins_score);
    assert_old_state_runs_as_before(orig, basins_score, "explore", "uniform", "everywhere");
}

/* ---- the held sweep and the inert-clone prediction ---- */

/* The guided preset with the sweep held or climbed and the inert-clone prediction set. */
/* The held sweep and the inert prediction as they were measured: on the guided preset without
 * its endgame, whose last picks climb around the best basins instead of sweeping. */
static struct ga *make_sweep(uint64_t seed, enum ga_sweep sweep, int inert)
{
    struct ga_config cfg = guided_config();
    cfg.sweep = sweep;
    cfg.inert = inert;
    cfg.endgame = 0;
    return make(NULL, seed, &cfg);
}

static struct ga *make_sweep_held(uint64_t seed)
{
    return make_sweep(seed, GA_SWEEP_HOLD, 0);
}

/* How many of a run's new candidates are the incumbent at its exact size and smoothing with
 * one categorical or bool changed. */
static size_t count_sweeps(struct ga *ga, objective_fn *f)
{
    size_t sweeps = 0;
    while (ga_done(ga) == GA_RUNNING) {
        const struct ga_candidate *c;
        size_t n;
        double inc[4];
        int have = ga_best(ga, inc, NULL) == 0;
        ga_ask(ga, &c, &n);
        for (size_t i = 0; have && i < n; i++) {
            const double *v = c[i].values;
            if (!c[i].clone && v[0] == inc[0] && v[1] == inc[1] &&
                (v[2] != inc[2]) + (v[3] != inc[3]) == 1)
                sweeps++;
        }
        tell_generation(ga, f);
    }
    return sweeps;
}

/* Held, the sweep compares the other categorical and bool values at the incumbent's size
 * and smoothing: a run meshes many such designs, a climbed sweep almost none; the same seed
 * gives the same run. */
Test(sweep, a_held_sweep_compares_basins_at_the_incumbents_sizes)
{
    struct ga *held = make_sweep(31, GA_SWEEP_HOLD, 0);
    struct ga *climbed = make_sweep(31, GA_SWEEP_CLIMB, 0);
    size_t h = count_sweeps(held, bowl_with_holes), c = count_sweeps(climbed, bowl_with_holes);
    cr_assert_geq(h, 8u, "a held sweep meshed %zu designs of the sweep", h);
    cr_assert_gt(h, 2 * c, "held %zu, climbed %zu", h, c);
    ga_free(held);
    ga_free(climbed);
    struct transcript a = {0}, b = {0};
    struct ga *x = make_sweep_held(8), *y = make_sweep_held(8);
    run_recorded(x, bowl_with_holes, &a);
    run_recorded(y, bowl_with_holes, &b);
    assert_same(&a, &b);
    ga_free(x);
    ga_free(y);
    free(a.v);
    free(b.v);
}

/* Serialized and restored mid-run, a held sweep continues identically; a state without
 * "sweep" (written before it existed) climbs it, as it ran; an unknown value is refused. */
Test(sweep, resumed_run_continues_and_old_states_climb_the_sweep)
{
    assert_resumes_identically(make_sweep_held, 2357, 5, 60, 11, "sweep", "hold");
    struct ga *orig = make_sweep(1357, GA_SWEEP_CLIMB, 0);
    for (int g = 0; g < 5; g++)
        tell_generation(orig, bowl_with_holes);
    assert_old_state_runs_as_before(orig, bowl_with_holes, "sweep", "climb", "stroll");
    struct ga_config cfg = guided_config();
    char err[256] = "";
    cfg.sweep = (enum ga_sweep)7;
    cr_assert_null(ga_new(&mixed, &cfg, 1, err, sizeof err));
    cr_assert(strstr(err, "sweep") != NULL, "%s", err);
}

/* The mesh of bowl_with_holes' designs where, without recombination, the algorithm makes no
 * difference (as Gmsh's recombination algorithm without recombination): a hash of the size,
 * the smoothing, the recombination and, with it only, the algorithm. */
static void inert_mesh(const double *v, char sha[65])
{
    uint64_t h = 1469598103934665603u;
    double key[4] = {v[0], v[1], v[3] ? v[2] : -1, v[3]};
    const unsigned char *p = (const unsigned char *)key;
    for (size_t i = 0; i < sizeof key; i++)
        h = (h ^ p[i]) * 1099511628211u;
    for (int q = 0; q < 4; q++)
        snprintf(sha + 16 * q, 17, "%016llx", (unsigned long long)(h + (uint64_t)q));
}

/* A score that is a function of inert_mesh's mesh: bowl()'s size and smoothing terms, and the
 * algorithm counting only with recombination (3 best, the others worse than none). */
static double inert_score(const double *v)
{
    double d = (v[0] - 0.4) * 10;
    return 0.5 + d * d + 0.1 * fabs(v[1] - 7) + (v[3] ? (v[2] == 3 ? 0 : 1) : 0.4);
}

/* Runs ga to its end told inert_mesh's hashes; returns how many meshes repeated an earlier
 * one and, in *late, how many of those were made after the run had seen a repeat without
 * recombination (which the prediction should then avoid). Records every candidate in t. */
static size_t run_inert(struct ga *ga, struct transcript *t, size_t *late)
{
    char seen[200][65];
    double sv[200][4];
    size_t nseen = 0, repeats = 0;
    int learnt = 0;
    *late = 0;
    while (ga_done(ga) == GA_RUNNING) {
        const struct ga_candidate *c;
        size_t n, last = 0;
        char err[256];
        ga_ask(ga, &c, &n);
        for (size_t i = 0; i < n; i++) {
            for (size_t k = 0; k < 4; k++)
                record(t, c[i].values[k]);
            record(t, c[i].clone);
            if (!c[i].clone && !c[i].told)
                last = i;
        }
        for (size_t i = 0; i <= last && i < n; i++) {
            if (c[i].clone || c[i].told)
                continue;
            char sha[65];
            int failed = 0;
            double s = inert_score(c[i].values);
            inert_mesh(c[i].values, sha);
            int again = 0;
            for (size_t j = 0; j < nseen && !failed; j++)
                if (!strcmp(seen[j], sha)) {
                    again = 1;
                    /* differing only in the algorithm, without recombination */
                    if (learnt)
                        (*late)++;
                    else if (!c[i].values[3] && sv[j][2] != c[i].values[2])
                        learnt = 1;
                }
            repeats += again;
            cr_assert_lt(nseen, 200u);
            memcpy(seen[nseen], sha, sizeof seen[nseen]);
            memcpy(sv[nseen++], c[i].values, sizeof sv[0]);
            cr_assert_eq(ga_tell_mesh(ga, i, s, failed, 0, sha, err, sizeof err), 0, "%s", err);
        }
    }
    return repeats;
}

/* With the prediction a run that has seen two designs differing only in the algorithm give
 * the same mesh without recombination meshes no more such repeats, and fewer repeats over
 * all than without it; the same seed gives the same run, and a resumed state continues it. */
Test(inert, a_seen_repeat_is_not_meshed_again)
{
    size_t with = 0, without = 0;
    for (uint64_t seed = 1; seed <= 6; seed++) {
        struct transcript a = {0}, b = {0};
        size_t late_on, late_off;
        struct ga *on = make_sweep(seed, GA_SWEEP_HOLD, 1);
        struct ga *off = make_sweep(seed, GA_SWEEP_HOLD, 0);
        with += run_inert(on, &a, &late_on);
        without += run_inert(off, &b, &late_off);
        cr_assert_eq(late_on, 0u, "seed %llu: %zu repeats after one was seen",
                     (unsigned long long)seed, late_on);
        ga_free(on);
        ga_free(off);
        free(a.v);
        free(b.v);
    }
    cr_assert_lt(with, without, "repeats %zu with the prediction, %zu without", with, without);

    struct transcript a = {0}, b = {0};
    size_t late;
    struct ga *x = make_sweep(3, GA_SWEEP_HOLD, 1), *y = NULL;
    /* 30 meshes told, then a copy through the JSON state runs on beside the original */
    for (int g = 0; g < 6; g++) {
        const struct ga_candidate *c;
        size_t n, last = 0;
        ga_ask(x, &c, &n);
        for (size_t i = 0; i < n; i++)
            if (!c[i].clone && !c[i].told)
                last = i;
        for (size_t i = 0; i <= last && i < n; i++) {
            if (c[i].clone || c[i].told)
                continue;
            char sha[65];
            inert_mesh(c[i].values, sha);
            cr_assert_eq(ga_tell_mesh(x, i, inert_score(c[i].values), 0, 0, sha, NULL, 0), 0);
        }
    }
    y = reload(x);
    json_t *st = ga_to_json(y);
    cr_assert(json_is_true(json_object_get(json_object_get(st, "config"), "inert")));
    json_decref(st);
    run_inert(x, &a, &late);
    run_inert(y, &b, &late);
    assert_same(&a, &b);
    ga_free(x);
    ga_free(y);
    free(a.v);
    free(b.v);
}

/* A state of orig (mid-run) without the non-string setting `field` (as written before it
 * existed) resumes exactly as orig runs on; with `bad` (stolen) it is refused, naming the
 * field. Frees orig. */
static void assert_old_state_without(struct ga *orig, const char *field, json_t *bad)
{
    json_t *st = ga_to_json(orig);
    json_t *config = json_object_get(st, "config");
    cr_assert_not_null(json_object_get(config, field));
    json_object_del(config, field);
    char err[256] = "";
    struct ga *old = ga_from_json(st, err, sizeof err);
    cr_assert_not_null(old, "%s", err);
    struct transcript a = {0}, b = {0};
    run_recorded(orig, bowl_with_holes, &a);
    run_recorded(old, bowl_with_holes, &b);
    assert_same(&a, &b);
    json_object_set_new(config, field, bad);
    cr_assert_null(ga_from_json(st, err, sizeof err));
    cr_assert(strstr(err, field) != NULL, "%s", err);
    json_decref(st);
    free(a.v);
    free(b.v);
    ga_free(orig);
    ga_free(old);
}

/* A state without "inert" (written before it existed) resumes without the prediction, as it
 * ran; a value that is not a bool is refused. */
Test(inert, a_state_without_the_setting_runs_as_before)
{
    struct ga *orig = make_sweep(1357, GA_SWEEP_CLIMB, 0);
    for (int g = 0; g < 5; g++)
        tell_generation(orig, bowl_with_holes);
    json_t *st = ga_to_json(orig);
    cr_assert(json_is_false(json_object_get(json_object_get(st, "config"), "inert")));
    json_decref(st);
    assert_old_state_without(orig, "inert", json_integer(1));
}

/* ---- the global picks' box ---- */

static struct ga *make_boxed(uint64_t seed)
{
    struct ga_config cfg = guided_config();
    cfg.global_box = 0.1;
    return make(NULL, seed, &cfg);
}

/* From generation 2 on, the global picks (the first and third of a generation of 4) lie in
 * the box of the five best evaluations so far, widened by 0.1 of each range (an integer by at
 * least 1, a size by up to one step of its gene); the run is that seed's every time and
 * differs from the run without the box. */
Test(global_box, global_picks_stay_near_the_best_evaluations)
{
    struct ga *ga = make_boxed(606);
    double hv[200][4], hs[200];
    size_t nh = 0, checked = 0;
    while (ga_done(ga) == GA_RUNNING) {
        const struct ga_candidate *c;
        size_t n;
        struct ga_stats st;
        ga_stats(ga, &st);
        ga_ask(ga, &c, &n);
        if (st.generation >= 2) {
            double lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY};
            size_t top[5];
            lowest_scores(hs, nh, top, 5);
            for (size_t t = 0; t < 5; t++)
                for (int k = 0; k < 2; k++) {
                    lo[k] = fmin(lo[k], hv[top[t]][k]);
                    hi[k] = fmax(hi[k], hv[top[t]][k]);
                }
            /* 0.1 of the size's range 0.6, and a clipped start is put back on the gene grid
             * (steps of 0.6 / 255) */
            double slo = lo[0] - 0.06 - 0.6 / 255, shi = hi[0] + 0.06 + 0.6 / 255;
            double mid = (lo[1] + hi[1]) / 2, half = fmax((hi[1] - lo[1]) / 2 + 1, 1);
            for (size_t i = 0; i < n && i <= 2; i += 2) {
                if (c[i].clone)
                    continue;
                cr_assert(c[i].values[0] >= slo - 1e-9 && c[i].values[0] <= shi + 1e-9,
                          "generation %u pick %zu: size %g outside [%g, %g]", st.generation, i,
                          c[i].values[0], slo, shi);
                cr_assert_leq(fabs(c[i].values[1] - mid), half + 1e-9,
                              "generation %u pick %zu: smoothing %g", st.generation, i,
                              c[i].values[1]);
                checked++;
            }
        }
        score_new(c, n, hv, hs, &nh);
        tell_generation(ga, bowl_with_holes);
    }
    cr_assert_geq(checked, 30u, "checked %zu picks", checked);
    ga_free(ga);
    struct ga *x = make_boxed(12), *y = make_boxed(12);
    struct ga *plain = make_sweep(12, GA_SWEEP_CLIMB, 0);
    assert_repeatable_and_changed_by(x, y, plain, bowl_with_holes, "the box");
    ga_free(x);
    ga_free(y);
    ga_free(plain);
}

/* Serialized and restored mid-run, a boxed run continues identically and the state keeps the
 * setting; a state without "global_box" (written before it existed) has no box and runs as
 * before; shares outside [0, 1] are refused, in a state and in ga_new. */
Test(global_box, resumed_run_continues_and_old_states_have_no_box)
{
    assert_resumes_identically(make_boxed, 4242, 9, 70, 17, "global_box", NULL);
    struct ga *orig = make_sweep(1357, GA_SWEEP_CLIMB, 0);
    for (int g = 0; g < 5; g++)
        tell_generation(orig, bowl_with_holes);
    json_t *st = ga_to_json(orig);
    cr_assert_eq(json_real_value(json_object_get(json_object_get(st, "config"), "global_box")), 0);
    json_decref(st);
    assert_old_state_without(orig, "global_box", json_real(1.5));
    char err[256] = "";
    struct ga_config cfg = guided_config();
    cfg.global_box = -0.1;
    cr_assert_null(ga_new(&mixed, &cfg, 1, err, sizeof err));
    cfg.global_box = NAN;
    cr_assert_null(ga_new(&mixed, &cfg, 1, err, sizeof err));
    cr_assert(strstr(err, "global_box") != NULL, "%s", err);
}
