/* ga/gp.c: the Gaussian-process ranking of model-guided breeding (ga/gp.h, ga/README.md).
 * Gaussian-process regression as in Rasmussen and Williams, "Gaussian Processes for Machine
 * Learning" (2006), chapter 2 and 5; the kernel over mixed inputs after CoCaBO (Ru et al.,
 * ICML 2020); the confidence bound of GP-UCB (Srinivas, Krause, Kakade, Seeger, "Gaussian
 * Process Optimization in the Bandit Setting", ICML 2010). No allocation outside ga_gp_fit,
 * no I/O, no random draws. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "gp.h"
#include "model.h"

static int continuous(const struct ga_var *v)
{
    return v->type == GA_REAL || v->type == GA_INT;
}

static double unit(const struct ga_var *v, double x)
{
    if (!continuous(v))
        return x;
    return v->max > v->min ? (x - v->min) / (v->max - v->min) : 0.5;
}

/* The correlation of two normalized designs under hyper-parameters `scale`: Matern-5/2 over
 * the reals and integers times exp(-scale_k) per differing categorical or bool k. */
static double corr(const struct ga_var *vars, size_t nvars, const double *scale,
                   const double *a, const double *b)
{
    double r2 = 0, mis = 0;
    for (size_t k = 0; k < nvars; k++) {
        if (continuous(&vars[k])) {
            double d = (a[k] - b[k]) / scale[k];
            r2 += d * d;
        } else if (a[k] != b[k]) {
            mis += scale[k];
        }
    }
    double r = sqrt(5.0 * r2);
    return (1.0 + r + r * r / 3.0) * exp(-r - mis);
}

/* In-place lower Cholesky factor of the n x n matrix a (row-major, lower triangle read).
 * Returns -1 when a is not numerically positive definite. */
static int cholesky(double *a, size_t n, size_t ld)
{
    for (size_t j = 0; j < n; j++) {
        double d = a[j * ld + j];
        for (size_t k = 0; k < j; k++)
            d -= a[j * ld + k] * a[j * ld + k];
        if (!(d > 1e-12))
            return -1;
        d = sqrt(d);
        a[j * ld + j] = d;
        for (size_t i = j + 1; i < n; i++) {
            double s = a[i * ld + j];
            for (size_t k = 0; k < j; k++)
                s -= a[i * ld + k] * a[j * ld + k];
            a[i * ld + j] = s / d;
        }
    }
    return 0;
}

/* Solves L u = b (forward) in place. */
static void solve_lower(const double *l, size_t n, size_t ld, double *b)
{
    for (size_t i = 0; i < n; i++) {
        double s = b[i];
        for (size_t k = 0; k < i; k++)
            s -= l[i * ld + k] * b[k];
        b[i] = s / l[i * ld + i];
    }
}

/* Solves L^T u = b (backward) in place. */
static void solve_upper(const double *l, size_t n, size_t ld, double *b)
{
    for (size_t i = n; i-- > 0;) {
        double s = b[i];
        for (size_t k = i + 1; k < n; k++)
            s -= l[k * ld + i] * b[k];
        b[i] = s / l[i * ld + i];
    }
}

/* The grids the coordinate search walks, in normalized units: a length scale of a real or
 * integer, the mismatch weight of a categorical or bool, the noise relative to the signal. */
static const double grid_len[] = {0.05, 0.1, 0.2, 0.35, 0.5, 0.8, 1.2, 2.0, 4.0};
static const double grid_mis[] = {0.02, 0.1, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0};
static const double grid_noise[] = {1e-6, 1e-4, 1e-3, 1e-2, 0.03, 0.1, 0.3};
#define LEN0 0.5
#define MIS0 1.0
#define NOISE0 1e-3

/* A weak log-normal prior on each hyper-parameter (its negative log, up to a constant), so
 * that ten points cannot make a length scale run to an end of its grid for nothing. */
static double penalty(double h, double centre, double width)
{
    double z = log(h / centre) / width;
    return 0.5 * z * z;
}

/* The negative log marginal likelihood of y (n points) with the constant mean and the signal
 * variance profiled out, plus the priors. Fills g->chol; sets *mean and *signal. */
static double nll(struct ga_gp *g, const double *y, const double *scale, double noise,
                  double *mean, double *signal)
{
    size_t n = g->n, ld = g->cap, nvars = g->nvars;
    double *l = g->chol, *u = g->kvec, *w = g->tmp;
    for (size_t i = 0; i < n; i++) {
        for (size_t j = 0; j < i; j++)
            l[i * ld + j] = corr(g->vars, nvars, scale, &g->x[i * nvars], &g->x[j * nvars]);
        l[i * ld + i] = 1.0 + noise;
    }
    if (cholesky(l, n, ld) < 0)
        return INFINITY;
    for (size_t i = 0; i < n; i++) {
        u[i] = y[i];
        w[i] = 1.0;
    }
    solve_lower(l, n, ld, u);
    solve_lower(l, n, ld, w);
    double uw = 0, ww = 0, rr = 0, logdet = 0, pen = 0;
    for (size_t i = 0; i < n; i++) {
        uw += u[i] * w[i];
        ww += w[i] * w[i];
    }
    *mean = uw / ww;
    for (size_t i = 0; i < n; i++) {
        double r = u[i] - *mean * w[i];
        rr += r * r;
        logdet += log(l[i * ld + i]);
    }
    *signal = rr / (double)n > 1e-12 ? rr / (double)n : 1e-12;
    for (size_t k = 0; k < nvars; k++)
        pen += continuous(&g->vars[k]) ? penalty(scale[k], LEN0, 1.0)
                                       : penalty(scale[k], MIS0, 1.5);
    pen += penalty(noise, NOISE0, 3.0);
    return 0.5 * (double)n * log(*signal) + logdet + pen;
}

static double normal_quantile(double p);

struct order_item {
    double score;
    size_t i;
};

/* The warped scores: every success its normal score by rank (ties share their mean rank;
 * Phi^-1((rank + 1/2) / nsucc)), a failure the worst of them. A copula warp, as HEBO and
 * Salinas et al. use: only the order of the scores counts, so a few huge scores of broken
 * meshes do not flatten the rest. */
static void warp(const double *score, const uint8_t *failed, const size_t *idx, size_t n,
                 double *y)
{
    size_t nsucc = 0;
    double worst = -INFINITY;
    for (size_t a = 0; a < n; a++)
        nsucc += !failed[idx[a]];
    /* idx is sorted with successes first by score, so ranks are positions. */
    for (size_t a = 0; a < nsucc;) {
        size_t b = a;
        while (b + 1 < nsucc && score[idx[b + 1]] == score[idx[a]])
            b++;
        double rank = 0.5 * (double)(a + b);
        double v = normal_quantile((rank + 0.5) / (double)nsucc);
        for (size_t c = a; c <= b; c++)
            y[c] = v;
        worst = v;
        a = b + 1;
    }
    for (size_t a = nsucc; a < n; a++)
        y[a] = worst;
}

void ga_gp_free(struct ga_gp *g)
{
    free(g->x);
    free(g->resid);
    free(g->chol);
    free(g->alpha);
    free(g->kvec);
    free(g->tmp);
    free(g->scale);
    free(g->unit);
    memset(g, 0, sizeof *g);
}

/* alpha = (C + noise I)^-1 resid from the factor. */
static void update_alpha(struct ga_gp *g)
{
    memcpy(g->alpha, g->resid, g->n * sizeof *g->alpha);
    solve_lower(g->chol, g->n, g->cap, g->alpha);
    solve_upper(g->chol, g->n, g->cap, g->alpha);
}

int ga_gp_fit(struct ga_gp *g, const struct ga_var *vars, size_t nvars, const double *values,
              const double *score, const uint8_t *failed, size_t n, size_t extra)
{
    size_t nsucc = 0, *idx = NULL, m;
    double *y = NULL, *trial = NULL;
    int rc = GA_ENOMEM;

    memset(g, 0, sizeof *g);
    g->vars = vars;
    g->nvars = nvars;
    for (size_t i = 0; i < n; i++)
        nsucc += !failed[i];
    if (nsucc < 2)
        return GA_ENOENT;
    m = n < GA_GP_MAX ? n : GA_GP_MAX;
    g->cap = m + extra;
    idx = malloc(2 * n * sizeof *idx);
    y = malloc(n * sizeof *y);
    trial = malloc(nvars * sizeof *trial);
    g->x = malloc(g->cap * nvars * sizeof *g->x);
    g->resid = malloc(g->cap * sizeof *g->resid);
    g->chol = malloc(g->cap * g->cap * sizeof *g->chol);
    g->alpha = malloc(g->cap * sizeof *g->alpha);
    g->kvec = malloc(g->cap * sizeof *g->kvec);
    g->tmp = malloc(g->cap * sizeof *g->tmp);
    g->scale = malloc(nvars * sizeof *g->scale);
    g->unit = malloc(nvars * sizeof *g->unit);
    if (!idx || !y || !trial || !g->x || !g->resid || !g->chol || !g->alpha || !g->kvec ||
        !g->tmp || !g->scale || !g->unit)
        goto out;

    /* Sorted (successes by score, then failures, ties by values) so the fit does not depend
     * on the order of tells; warped over every evaluation, then at most GA_GP_MAX kept: the
     * best half of them and an even spread of the rest. */
    ga_model_order(values, score, failed, nvars, n, idx);
    warp(score, failed, idx, n, y);
    for (size_t a = 0; a < m; a++) {
        size_t src = a;
        if (n > m && a >= m / 2)
            src = m / 2 + (a - m / 2) * (n - m / 2) / (m - m / 2);
        for (size_t k = 0; k < nvars; k++)
            g->x[a * nvars + k] = unit(&vars[k], values[idx[src] * nvars + k]);
        y[a] = y[src]; /* src >= a: nothing needed later is overwritten */
    }
    g->n = m;

    /* Coordinate search of the marginal likelihood: two sweeps over the hyper-parameters,
     * each set to the best value of its grid with the others fixed; ties keep the current. */
    for (size_t k = 0; k < nvars; k++)
        g->scale[k] = continuous(&vars[k]) ? LEN0 : MIS0;
    g->noise = NOISE0;
    double best = nll(g, y, g->scale, g->noise, &g->mean, &g->signal);
    for (int sweep = 0; sweep < 2; sweep++) {
        for (size_t k = 0; k <= nvars; k++) {
            const double *grid = k == nvars ? grid_noise
                                 : continuous(&vars[k]) ? grid_len
                                                        : grid_mis;
            size_t ng = k == nvars ? sizeof grid_noise / sizeof *grid_noise
                        : continuous(&vars[k]) ? sizeof grid_len / sizeof *grid_len
                                               : sizeof grid_mis / sizeof *grid_mis;
            for (size_t t = 0; t < ng; t++) {
                double mean, signal, noise = g->noise, v;
                memcpy(trial, g->scale, nvars * sizeof *trial);
                if (k == nvars)
                    noise = grid[t];
                else
                    trial[k] = grid[t];
                v = nll(g, y, trial, noise, &mean, &signal);
                if (v < best) {
                    best = v;
                    memcpy(g->scale, trial, nvars * sizeof *trial);
                    g->noise = noise;
                }
            }
        }
    }
    if (!isfinite(nll(g, y, g->scale, g->noise, &g->mean, &g->signal))) {
        rc = GA_ENOENT; /* never positive definite: no ranking from this model */
        goto out;
    }
    for (size_t a = 0; a < m; a++)
        g->resid[a] = y[a] - g->mean;
    update_alpha(g);
    rc = 0;
out:
    free(idx);
    free(y);
    free(trial);
    if (rc < 0)
        ga_gp_free(g);
    return rc;
}

/* kvec = the correlations of u with every training point; returns the posterior mean
 * (relative to the fitted mean) and leaves L^-1 kvec in tmp. */
static double posterior(struct ga_gp *g, const double *u)
{
    double mu = 0;
    for (size_t i = 0; i < g->n; i++) {
        g->kvec[i] = corr(g->vars, g->nvars, g->scale, u, &g->x[i * g->nvars]);
        mu += g->kvec[i] * g->alpha[i];
    }
    memcpy(g->tmp, g->kvec, g->n * sizeof *g->tmp);
    solve_lower(g->chol, g->n, g->cap, g->tmp);
    return mu;
}

static void to_unit(const struct ga_gp *g, const double *values, double *u)
{
    for (size_t k = 0; k < g->nvars; k++)
        u[k] = unit(&g->vars[k], values[k]);
}

void ga_gp_predict(struct ga_gp *g, const double *values, double *mean, double *sd)
{
    double vv = 0;
    to_unit(g, values, g->unit);
    *mean = posterior(g, g->unit);
    for (size_t i = 0; i < g->n; i++)
        vv += g->tmp[i] * g->tmp[i];
    *sd = sqrt(g->signal * (1.0 - vv > 1e-12 ? 1.0 - vv : 1e-12));
    *mean += g->mean;
}

double ga_gp_rank(struct ga_gp *g, const double *values)
{
    double mean, sd;
    ga_gp_predict(g, values, &mean, &sd);
    return -(mean - GA_GP_KAPPA * sd);
}

void ga_gp_believe(struct ga_gp *g, const double *values)
{
    size_t n = g->n, ld = g->cap, nvars = g->nvars;
    if (n >= g->cap)
        return;
    double *u = &g->x[n * nvars], mu, ll = 0;
    to_unit(g, values, u);
    mu = posterior(g, u);
    for (size_t i = 0; i < n; i++) {
        g->chol[n * ld + i] = g->tmp[i];
        ll += g->tmp[i] * g->tmp[i];
    }
    double d = 1.0 + g->noise - ll;
    g->chol[n * ld + n] = sqrt(d > 1e-12 ? d : 1e-12);
    g->resid[n] = mu;
    g->n++;
    update_alpha(g);
}

/* Acklam's rational approximation of the standard normal quantile (relative error below
 * 1.2e-9), enough for a warp that only has to keep the order. */
static double normal_quantile(double p)
{
    static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02,
                               -2.759285104469687e+02, 1.383577518672690e+02,
                               -3.066479806614716e+01, 2.506628277459239e+00};
    static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02,
                               -1.556989798598866e+02, 6.680131188771972e+01,
                               -1.328068155288572e+01};
    static const double c[] = {-7.784894002430293e-03, -3.223964580411365e-01,
                               -2.400758277161838e+00, -2.549732539343734e+00,
                               4.374664141464968e+00, 2.938163982698783e+00};
    static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01,
                               2.445134137142996e+00, 3.754408661907416e+00};
    double q, r;
    if (p < 0.02425) {
        q = sqrt(-2 * log(p));
        return (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
               ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
    }
    if (p > 1 - 0.02425) {
        q = sqrt(-2 * log(1 - p));
        return -(((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
               ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1);
    }
    q = p - 0.5;
    r = q * q;
    return (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
           (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1);
}
