/* ga/model.c: the Parzen density ratio that ranks candidates in model-guided breeding. The
 * estimator follows the Tree-structured Parzen Estimator (Bergstra, Bardenet, Bengio, Kegl,
 * "Algorithms for Hyper-Parameter Optimization", 2011) in its joint ("multivariate") form as
 * Optuna's TPE sampler builds it: per group one kernel per evaluation plus a broad prior,
 * Scott-like bandwidths with Optuna's "magic clip", and its categorical kernel. What differs
 * is said where it stands. No allocation outside ga_model_fit, no I/O. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "model.h"
#include "ops.h"

/* Optuna's prior_weight: the prior component weighs as much as one evaluation, and a
 * categorical kernel puts prior_weight / k on every value besides 1 on its own. */
#define PRIOR_WEIGHT 1.0
/* Optuna's multivariate bandwidth: 0.2 * n^(-1 / (d + 4)) of the range (SIGMA0_MAGNITUDE). */
#define SIGMA0 0.2
#define GOOD_MAX 25 /* Optuna's default gamma caps the good group at 25 */

static int continuous(const struct ga_var *v)
{
    return v->type == GA_REAL || v->type == GA_INT;
}

/* The interval a continuous variable is normalized over. An integer owns [k - 0.5, k + 0.5),
 * as in Optuna, so both ends get a full share of the kernel's mass. */
static void bounds(const struct ga_var *v, double *lo, double *hi)
{
    *lo = v->type == GA_INT ? v->min - 0.5 : v->min;
    *hi = v->type == GA_INT ? v->max + 0.5 : v->max;
}

static double normalize(const struct ga_var *v, double x)
{
    double lo, hi;
    bounds(v, &lo, &hi);
    return hi > lo ? (x - lo) / (hi - lo) : 0.5;
}

static double std_normal_cdf(double t)
{
    return 0.5 * erfc(-t / sqrt(2.0));
}

/* log of the mass of N(mu, sigma) inside [0, 1]: the truncated kernel's normalizer. A kernel
 * far outside [0, 1] cannot occur (mu is always inside), so the mass is never 0. */
static double log_mass(double mu, double sigma)
{
    double m = std_normal_cdf((1 - mu) / sigma) - std_normal_cdf(-mu / sigma);
    return log(m > 1e-300 ? m : 1e-300);
}

static void parzen_free(struct ga_parzen *p)
{
    free(p->mu);
    free(p->lognorm);
    free(p->sigma);
    memset(p, 0, sizeof *p);
}

static int parzen_alloc(struct ga_parzen *p, size_t cap, size_t nvars)
{
    size_t c = cap ? cap : 1;
    p->n = 0;
    p->cap = cap;
    p->mu = malloc(c * nvars * sizeof *p->mu);
    p->lognorm = malloc(c * nvars * sizeof *p->lognorm);
    p->sigma = malloc(c * nvars * sizeof *p->sigma);
    return p->mu && p->lognorm && p->sigma ? 0 : GA_ENOMEM;
}

/* The bandwidth of a group of n kernels over d variables: Optuna's multivariate sigma0,
 * 0.2 * n^(-1/(d+4)) of the range, clipped to [1 / min(100, n + 1), 1] (its magic clip). */
static double bandwidth(size_t n, size_t d)
{
    double nn = n > 0 ? (double)n : 1.0;
    double s = SIGMA0 * pow(nn, -1.0 / ((double)d + 4.0));
    double smin = 1.0 / fmin(100.0, nn + 1.0);
    return s < smin ? smin : s > 1.0 ? 1.0 : s;
}

static void parzen_put(struct ga_parzen *p, const struct ga_var *vars, size_t nvars,
                       const double *values, double sigma)
{
    size_t i = p->n++;
    for (size_t k = 0; k < nvars; k++) {
        double *mu = &p->mu[i * nvars + k];
        p->sigma[i * nvars + k] = sigma;
        if (continuous(&vars[k])) {
            *mu = normalize(&vars[k], values[k]);
            p->lognorm[i * nvars + k] = log_mass(*mu, sigma);
        } else {
            *mu = values[k];
            p->lognorm[i * nvars + k] = 0;
        }
    }
}

/* log of kernel i's density in variable k at u (a normalized coordinate or an index). The
 * constant -log(sqrt(2 pi)) is left out: it is the same in both groups. */
static double kernel_log1(const struct ga_parzen *p, const struct ga_var *v, size_t nvars,
                          size_t i, size_t k, double u)
{
    double mu = p->mu[i * nvars + k];
    if (continuous(v)) {
        double sigma = p->sigma[i * nvars + k], z = (u - mu) / sigma;
        return -0.5 * z * z - log(sigma) - p->lognorm[i * nvars + k];
    }
    /* (1 on its own value + PRIOR_WEIGHT spread evenly) / (1 + PRIOR_WEIGHT) */
    double nv = v->nvalues ? v->nvalues : 2;
    return log((PRIOR_WEIGHT / nv + (u == mu ? 1.0 : 0.0)) / (1.0 + PRIOR_WEIGHT));
}

/* The prior in variable k: N(0.5, 1) truncated to [0, 1], or uniform over the values. */
static double prior_log1(const struct ga_var *v, double u)
{
    if (continuous(v)) {
        double z = u - 0.5;
        return -0.5 * z * z - log_mass(0.5, 1.0);
    }
    return -log(v->nvalues ? v->nvalues : 2);
}

/* Adds e^t to a sum kept as e^top * acc: a running maximum, so it neither overflows nor
 * depends on anything but the order of the terms. */
static void logsum_add(double *top, double *acc, double t)
{
    if (t > *top) {
        *acc = *acc * exp(*top - t) + 1.0;
        *top = t;
    } else {
        *acc += exp(t - *top);
    }
}

/* log of the group's density at u: one mixture of product kernels, every kernel weighing 1
 * and the prior PRIOR_WEIGHT. Joint rather than one density per variable (TPE's original
 * form, Optuna's default): on Gmsh the good settings are combinations (an algorithm with
 * recombination and a size), and the one-by-one form did no better in bench_optimizers. */
static double parzen_log(const struct ga_parzen *p, const struct ga_var *vars, size_t nvars,
                         const double *u)
{
    double top = log(PRIOR_WEIGHT), acc = 1.0;
    for (size_t k = 0; k < nvars; k++)
        top += prior_log1(&vars[k], u[k]);
    for (size_t i = 0; i < p->n; i++) {
        double t = 0;
        for (size_t k = 0; k < nvars; k++)
            t += kernel_log1(p, &vars[k], nvars, i, k, u[k]);
        logsum_add(&top, &acc, t);
    }
    return top + log(acc) - log((double)p->n + PRIOR_WEIGHT);
}

/* ---- fitting ---- */

struct order_ctx {
    const double *values, *score;
    const uint8_t *failed;
    size_t nvars;
};

/* Successes first, by score, then failures; ties by the values, so the split and every sum
 * are the same whatever order the evaluations were told in. */
static int eval_before(const struct order_ctx *c, size_t a, size_t b)
{
    if (c->failed[a] != c->failed[b])
        return !c->failed[a];
    if (!c->failed[a] && c->score[a] != c->score[b])
        return c->score[a] < c->score[b];
    for (size_t k = 0; k < c->nvars; k++) {
        double x = c->values[a * c->nvars + k], y = c->values[b * c->nvars + k];
        if (x != y)
            return x < y;
    }
    return 0;
}

static int eval_before_cb(const void *c, size_t a, size_t b)
{
    return eval_before(c, a, b);
}

void ga_model_order(const double *values, const double *score, const uint8_t *failed,
                    size_t nvars, size_t n, size_t *idx)
{
    struct order_ctx ctx = {values, score, failed, nvars};
    for (size_t i = 0; i < n; i++)
        idx[i] = i;
    ga_ops_sort(idx, idx + n, n, eval_before_cb, &ctx);
}

void ga_model_free(struct ga_model *m)
{
    parzen_free(&m->good);
    parzen_free(&m->bad);
    free(m->unit);
    m->unit = NULL;
}

/* Whether evaluation idx[i]'s mesh is the mesh of an evaluation sorted before it. */
static int repeats_mesh(const size_t *idx, size_t i, const uint8_t *mesh, const uint8_t *hasmesh)
{
    if (!mesh || !hasmesh[idx[i]])
        return 0;
    for (size_t j = 0; j < i; j++)
        if (hasmesh[idx[j]] && memcmp(&mesh[idx[j] * 32], &mesh[idx[i] * 32], 32) == 0)
            return 1;
    return 0;
}

int ga_model_fit(struct ga_model *m, const struct ga_var *vars, size_t nvars,
                 const double *values, const double *score, const uint8_t *failed,
                 const uint8_t *mesh, const uint8_t *hasmesh, size_t n, size_t extra)
{
    size_t *idx = NULL, nsucc = 0, ngood, kept = 0;
    int rc = GA_ENOMEM;

    memset(m, 0, sizeof *m);
    m->vars = vars;
    m->nvars = nvars;
    for (size_t i = 0; i < n; i++)
        nsucc += !failed[i];
    if (nsucc == 0)
        return GA_ENOENT;
    /* Optuna's default gamma, min(ceil(0.1 n), 25), at least one. */
    ngood = (nsucc + 9) / 10;
    if (ngood > GOOD_MAX)
        ngood = GOOD_MAX;
    if (ngood < 1)
        ngood = 1;

    idx = malloc(3 * n * sizeof *idx);
    m->unit = malloc(nvars * sizeof *m->unit);
    if (!idx || !m->unit || parzen_alloc(&m->good, ngood, nvars) < 0 ||
        parzen_alloc(&m->bad, n + extra, nvars) < 0)
        goto out;
    ga_model_order(values, score, failed, nvars, n, idx);
    /* A parameter set that gave a mesh already scored (same mesh_sha256) taught nothing: it
     * is not good a second time but joins the bad group, so the model stops proposing more
     * settings that land on that mesh. Many Gmsh settings give the very same mesh, and
     * without this the good group filled with copies of one mesh and every pick clung to it.
     * Good: the first ngood successes that are new meshes, in sorted order. */
    size_t *rest = idx + 2 * n, nrest = 0;
    for (size_t i = 0; i < n; i++) {
        if (kept < ngood && !failed[idx[i]] && !repeats_mesh(idx, i, mesh, hasmesh))
            idx[n + kept++] = idx[i];
        else
            rest[nrest++] = idx[i];
    }
    m->sigma_good = bandwidth(kept, nvars);
    m->sigma_bad = bandwidth(nrest, nvars);
    for (size_t i = 0; i < kept; i++)
        parzen_put(&m->good, vars, nvars, &values[idx[n + i] * nvars], m->sigma_good);
    for (size_t i = 0; i < nrest; i++)
        parzen_put(&m->bad, vars, nvars, &values[rest[i] * nvars], m->sigma_bad);
    rc = 0;
out:
    free(idx);
    if (rc < 0)
        ga_model_free(m);
    return rc;
}

static void to_unit(const struct ga_model *m, const double *values, double *u)
{
    for (size_t k = 0; k < m->nvars; k++)
        u[k] = continuous(&m->vars[k]) ? normalize(&m->vars[k], values[k]) : values[k];
}

double ga_model_rank(struct ga_model *m, const double *values)
{
    to_unit(m, values, m->unit);
    return parzen_log(&m->good, m->vars, m->nvars, m->unit) -
           parzen_log(&m->bad, m->vars, m->nvars, m->unit);
}

void ga_model_lie(struct ga_model *m, const double *values)
{
    if (m->bad.n < m->bad.cap)
        parzen_put(&m->bad, m->vars, m->nvars, values, m->sigma_bad);
}

/* Draws variable k from kernel i of the good group (i == n: the prior) into values[k]. */
static void draw_var(const struct ga_model *m, struct ga_rng *rng, size_t i, size_t k,
                     double *values)
{
    const struct ga_parzen *p = &m->good;
    const struct ga_var *v = &m->vars[k];
    if (continuous(v)) {
        double mu = i < p->n ? p->mu[i * m->nvars + k] : 0.5;
        double sigma = i < p->n ? p->sigma[i * m->nvars + k] : 1.0, u = -1, lo, hi;
        /* Rejection from the truncated kernel; its mass in [0, 1] is at least ~0.3 for
         * sigma <= 1 and mu inside, so 32 tries almost never run out (then uniform). */
        for (int t = 0; t < 32 && !(u >= 0 && u <= 1); t++)
            u = mu + sigma * ga_rng_normal(rng);
        if (!(u >= 0 && u <= 1))
            u = ga_rng_uniform(rng);
        bounds(v, &lo, &hi);
        double x = lo + u * (hi - lo);
        if (v->type == GA_INT)
            x = round(x);
        values[k] = x < v->min ? v->min : x > v->max ? v->max : x;
    } else {
        unsigned nv = v->nvalues ? v->nvalues : 2;
        /* own value with weight 1, every value with PRIOR_WEIGHT / nv */
        if (i < p->n && ga_rng_uniform(rng) < 1.0 / (1.0 + PRIOR_WEIGHT))
            values[k] = p->mu[i * m->nvars + k];
        else
            values[k] = (double)ga_rng_below(rng, nv);
    }
}

void ga_model_sample(const struct ga_model *m, struct ga_rng *rng, double *values)
{
    /* The prior is component n, drawn with weight PRIOR_WEIGHT = 1 like each kernel. */
    size_t i = (size_t)ga_rng_below(rng, m->good.n + 1);
    for (size_t k = 0; k < m->nvars; k++)
        draw_var(m, rng, i, k, values);
}

void ga_model_sample_mix(const struct ga_model *m, struct ga_rng *rng, double *values)
{
    for (size_t k = 0; k < m->nvars; k++)
        draw_var(m, rng, (size_t)ga_rng_below(rng, m->good.n + 1), k, values);
}
