/* tests/test_ga_breed.c: deferred breeding (ga.h, "breeding elsewhere"): a GA whose caller
 * builds each generation with ga_breed_next takes exactly the course of one that builds inside
 * ga_ask and ga_tell: the same candidates, the same state text after every generation, the same
 * best, with the guided preset's Gaussian process, its Parzen ranking, the paper's breeding,
 * observations from elsewhere and a first generation made only of clones. */
#include <criterion/criterion.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "../ga/ga.h"

static const struct ga_var vars[] = {
    {"size", GA_REAL, 0.1, 0.7, 0, 0},
    {"factor", GA_REAL, 0.5, 2.0, 0, 0},
    {"smoothing", GA_INT, 0, 10, 0, 4},
    {"algorithm", GA_CATEGORICAL, 0, 0, 5, 0},
    {"recombine", GA_BOOL, 0, 0, 0, 0},
};
static const struct ga_space space = {vars, 5};

/* A bowl with a failing corner, so failures enter the history too. */
static double objective(const double *v, int *failed)
{
    double d = (v[0] - 0.4) * 10, e = v[1] - 1.2;
    *failed = v[0] > 0.66 && v[1] > 1.9;
    return 0.5 + d * d + e * e + 0.1 * fabs(v[2] - 7) + (v[3] == 3 ? 0 : 1) + (v[4] ? 0 : 0.5);
}

/* What a run shows its caller, in order: every asked candidate's values and clone mark, and
 * the state text after every generation. */
struct course {
    char *text;
    size_t len, cap;
    unsigned generations;
    double best;
};

static void put(struct course *c, const char *s)
{
    size_t n = strlen(s);
    if (c->len + n + 1 > c->cap) {
        c->cap = (c->len + n + 1) * 2;
        c->text = realloc(c->text, c->cap);
        cr_assert_not_null(c->text);
    }
    memcpy(c->text + c->len, s, n + 1);
    c->len += n;
}

static void put_state(struct course *c, const struct ga *ga)
{
    json_t *st = ga_to_json(ga);
    char *s = json_dumps(st, JSON_COMPACT | JSON_SORT_KEYS | JSON_REAL_PRECISION(17));
    cr_assert_not_null(s);
    put(c, s);
    put(c, "\n");
    free(s);
    json_decref(st);
}

/* Asks and tells one generation (every candidate that needs a tell, in index order). */
static void tell_all(struct ga *ga, struct course *c)
{
    const struct ga_candidate *cand;
    size_t n;
    char err[256], line[128];
    cr_assert_eq(ga_ask(ga, &cand, &n), 0);
    for (size_t i = 0; i < n; i++) {
        for (size_t k = 0; k < space.nvars; k++) {
            snprintf(line, sizeof line, "%.17g ", cand[i].values[k]);
            put(c, line);
        }
        snprintf(line, sizeof line, "clone %d\n", (int)cand[i].clone);
        put(c, line);
    }
    for (size_t i = 0; i < n; i++) {
        int failed;
        double s;
        if (cand[i].clone != GA_CLONE_NONE)
            continue;
        s = objective(cand[i].values, &failed);
        cr_assert_eq(ga_tell(ga, i, s, failed, 0, err, sizeof err), 0, "%s", err);
    }
}

static struct ga *make(const struct ga_config *cfg, uint64_t seed, int observe)
{
    char err[256] = "";
    struct ga *ga = ga_new(&space, cfg, seed, err, sizeof err);
    cr_assert_not_null(ga, "%s", err);
    /* Observations train generation 1's guided picks (ga_build_initial). */
    for (int i = 0; i < observe; i++) {
        double v[5] = {0.1 + 0.05 * i, 0.5 + 0.1 * i, i % 11, i % 5, i % 2};
        int failed;
        double s = objective(v, &failed);
        cr_assert_eq(ga_observe(ga, v, s, failed, err, sizeof err), 0, "%s", err);
    }
    return ga;
}

/* The whole run, built inside ask and tell as today's callers do. */
static void run_inline(struct ga *ga, struct course *c)
{
    while (ga_done(ga) == GA_RUNNING) {
        tell_all(ga, c);
        put_state(c, ga);
        c->generations++;
    }
    cr_assert_eq(ga_best(ga, NULL, &c->best), 0);
}

/* The same run with every build left to ga_breed_next. Between the tell that completes a
 * generation and the breed, the GA must not have moved on: its generation number and stop are
 * still the completed generation's. */
static void run_deferred(struct ga *ga, struct course *c)
{
    const struct ga_candidate *cand;
    size_t n;
    ga_defer_breeding(ga, 1);
    cr_assert(ga_breed_due(ga), "generation 1 is due before the first ask");
    cr_assert_eq(ga_ask(ga, &cand, &n), GA_ESTATE);
    cr_assert_eq(n, 0);
    while (ga_done(ga) == GA_RUNNING) {
        struct ga_stats before, after;
        if (ga_breed_due(ga)) {
            cr_assert_eq(ga_breed_next(ga), 0);
            continue;
        }
        ga_stats(ga, &before);
        tell_all(ga, c);
        ga_stats(ga, &after);
        cr_assert_eq(after.generation, before.generation, "a deferred tell bred");
        cr_assert(ga_breed_due(ga), "a complete generation is due");
        cr_assert_eq(ga_ask(ga, &cand, &n), GA_ESTATE, "ga_ask built in deferred mode");
        cr_assert_eq(ga_breed_next(ga), 0);
        cr_assert(!ga_breed_due(ga) || ga_done(ga) != GA_RUNNING);
        put_state(c, ga);
        c->generations++;
    }
    cr_assert_eq(ga_breed_next(ga), GA_ESTATE, "nothing is due once stopped");
    cr_assert_eq(ga_best(ga, NULL, &c->best), 0);
}

static void expect_same_course(const struct ga_config *cfg, uint64_t seed, int observe)
{
    struct course a = {0}, b = {0};
    struct ga *x = make(cfg, seed, observe), *y = make(cfg, seed, observe);
    run_inline(x, &a);
    run_deferred(y, &b);
    cr_assert_gt(a.generations, 2, "a run of several generations");
    cr_assert_eq(a.generations, b.generations);
    cr_assert_str_eq(a.text, b.text, "seed %llu: the deferred run took another course",
                     (unsigned long long)seed);
    cr_assert_eq(memcmp(&a.best, &b.best, sizeof a.best), 0);
    cr_assert_eq(ga_done(x), ga_done(y));
    ga_free(x);
    ga_free(y);
    free(a.text);
    free(b.text);
}

Test(breed, guided_gaussian_process_is_the_same_deferred)
{
    struct ga_config cfg;
    cr_assert_eq(ga_config_preset("guided", &cfg), 0);
    cr_assert_eq(cfg.surrogate, GA_SURROGATE_GP);
    cfg.max_iterations = 40;
    for (uint64_t seed = 1; seed <= 3; seed++)
        expect_same_course(&cfg, seed, 0);
}

Test(breed, guided_with_observations_is_the_same_deferred)
{
    struct ga_config cfg;
    cr_assert_eq(ga_config_preset("guided", &cfg), 0);
    cfg.max_iterations = 30;
    expect_same_course(&cfg, 5, 12);
    cfg.surrogate = GA_SURROGATE_PARZEN;
    expect_same_course(&cfg, 6, 12);
}

Test(breed, paper_presets_are_the_same_deferred)
{
    struct ga_config cfg;
    cr_assert_eq(ga_config_preset("fast", &cfg), 0);
    expect_same_course(&cfg, 11, 0);
    cr_assert_eq(ga_config_preset("slow", &cfg), 0);
    cfg.max_iterations = 150;
    expect_same_course(&cfg, 12, 0);
}

/* Two bools: four parameter sets, all observed, so generation 1 is made only of history clones.
 * Inline, the first ask returns it and the second completes it; deferred, it is shown once
 * (not due while nobody asked), then due. */
static const struct ga_var two_bools[] = {
    {"x", GA_BOOL, 0, 0, 0, 0},
    {"y", GA_BOOL, 0, 0, 0, 0},
};

Test(breed, a_first_generation_of_clones_is_shown_before_it_is_completed)
{
    struct ga_space sp = {two_bools, 2};
    struct ga_config cfg;
    struct ga *x, *y;
    const struct ga_candidate *c;
    size_t n, m;
    char err[256] = "";
    cr_assert_eq(ga_config_preset("fast", &cfg), 0);
    cfg.initial_population = 4;
    cfg.population = 2;
    x = ga_new(&sp, &cfg, 3, err, sizeof err);
    y = ga_new(&sp, &cfg, 3, err, sizeof err);
    cr_assert(x && y, "%s", err);
    for (int i = 0; i < 4; i++) {
        double v[2] = {i & 1, i >> 1};
        cr_assert_eq(ga_observe(x, v, 1.0 + i, 0, err, sizeof err), 0, "%s", err);
        cr_assert_eq(ga_observe(y, v, 1.0 + i, 0, err, sizeof err), 0, "%s", err);
    }
    ga_defer_breeding(y, 1);
    cr_assert_eq(ga_ask(x, &c, &n), 0);
    cr_assert_eq(ga_breed_next(y), 0);
    cr_assert(!ga_breed_due(y), "generation 1 was not shown yet");
    cr_assert_eq(ga_ask(y, &c, &m), 0);
    cr_assert_eq(n, m);
    for (size_t i = 0; i < n; i++)
        cr_assert_eq(c[i].clone, GA_CLONE_HISTORY);
    cr_assert(ga_breed_due(y), "shown once, it is complete");
    cr_assert_eq(ga_breed_next(y), 0);
    ga_ask(x, &c, &n); /* inline: completes generation 1 */
    {
        json_t *a = ga_to_json(x), *b = ga_to_json(y);
        char *ta = json_dumps(a, JSON_SORT_KEYS), *tb = json_dumps(b, JSON_SORT_KEYS);
        cr_assert_str_eq(ta, tb);
        free(ta);
        free(tb);
        json_decref(a);
        json_decref(b);
    }
    ga_free(x);
    ga_free(y);
}

/* A state saved from a deferred GA between generations reloads inline, as any state does:
 * the mode is the caller's, not the state's. */
Test(breed, a_deferred_gas_state_resumes_like_any_other)
{
    struct ga_config cfg;
    struct course skip = {0}, a = {0}, b = {0};
    char err[256] = "";
    cr_assert_eq(ga_config_preset("guided", &cfg), 0);
    cfg.max_iterations = 30;
    struct ga *x = make(&cfg, 9, 0), *y = make(&cfg, 9, 0), *z;
    ga_defer_breeding(y, 1);
    cr_assert_eq(ga_breed_next(y), 0);
    for (int g = 0; g < 3; g++) {
        tell_all(x, &skip);
        tell_all(y, &skip);
        cr_assert_eq(ga_breed_next(y), 0);
    }
    json_t *st = ga_to_json(y);
    z = ga_from_json(st, err, sizeof err);
    cr_assert_not_null(z, "%s", err);
    json_decref(st);
    run_inline(x, &a);
    run_inline(z, &b);
    cr_assert_str_eq(a.text, b.text);
    cr_assert_eq(a.best, b.best);
    ga_free(x);
    ga_free(y);
    ga_free(z);
    free(a.text);
    free(b.text);
    free(skip.text);
}
