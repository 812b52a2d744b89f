/* ga/gp.h: a Gaussian-process surrogate over the decoded mixed design space, the ranking of
 * the guided preset's candidates (ga/README.md, "The Gaussian-process ranking"): reals and
 * integers normalized to [0, 1] under a Matern-5/2 kernel with one length scale each, times
 * exp(-theta_k) for every categorical or bool k on which two designs differ (an overlap
 * kernel with a weight per variable, as in CoCaBO's and CASMOPOLITAN's mixed kernels).
 * Scores are warped to normal ranks, failures imputed as the worst, hyper-parameters chosen
 * by a deterministic coordinate search of the marginal likelihood over fixed grids, and
 * candidates ranked by a lower confidence bound, mean - GA_GP_KAPPA sd. Like ga/model.c it
 * is a pure function of the set of evaluations it is fitted to (not of their order) and keeps
 * no state between generations, so the GA's JSON state needs nothing of it. */
#ifndef GA_GP_H
#define GA_GP_H

#include <stddef.h>
#include <stdint.h>

#include "ga.h"

/* At most this many evaluations are fitted (the best half and an even spread of the rest).
 * The fit runs where ga_tell runs (the daemon's loop): about 130 Cholesky factorizations of
 * up to GA_GP_MAX points, some 50 ms at 90 points on a loaded 2-core machine, 0.2 s at 150. */
#define GA_GP_MAX 120

/* The weight of the uncertainty in the ranking. Chosen on the replay of bench_optimizers'
 * evaluations (ga/README.md): 1 and 3 explored too little, 8 and 12 too much; the expected
 * improvement and the posterior mean alone did worse than 3. */
#define GA_GP_KAPPA 5.0

struct ga_gp {
    const struct ga_var *vars; /* borrowed from the GA */
    size_t nvars;
    size_t n, cap;             /* training points (evaluations, then believed picks) */
    double *x;                 /* cap * nvars: normalized reals/ints, indices otherwise */
    double *resid;             /* cap: warped score minus the fitted mean */
    double *chol;              /* cap * cap: lower Cholesky factor of the correlation + noise */
    double *alpha;             /* cap: (C + noise I)^-1 resid */
    double *kvec, *tmp;        /* scratch, cap each */
    double *unit;              /* scratch: a design in normalized coordinates */
    double *scale;             /* nvars: length scale (reals/ints) or mismatch weight */
    double noise;              /* noise variance relative to the signal's */
    double mean, signal;       /* fitted constant mean and signal variance (warped units) */
};

/* Fits the GP to n evaluations (values n * nvars decoded, score, failed). Returns 0,
 * GA_ENOENT when fewer than two succeeded, or GA_ENOMEM; on failure the GP is empty and may
 * be freed. `extra` reserves room for that many ga_gp_believe calls. */
int ga_gp_fit(struct ga_gp *g, const struct ga_var *vars, size_t nvars, const double *values,
              const double *score, const uint8_t *failed, size_t n, size_t extra);

void ga_gp_free(struct ga_gp *g);

/* Posterior mean and standard deviation (of the latent function, warped units) at values. */
void ga_gp_predict(struct ga_gp *g, const double *values, double *mean, double *sd);

/* The rank of a candidate, higher is better: minus the lower confidence bound of its warped
 * score, -(mean - GA_GP_KAPPA sd). */
double ga_gp_rank(struct ga_gp *g, const double *values);

/* "Kriging believer" (Ginsbourger, Le Riche, Carraro 2010): adds values as an evaluation
 * whose score is the posterior mean there, so the next pick of the same generation sees the
 * uncertainty there gone and lands elsewhere. At most `extra` times per fit. */
void ga_gp_believe(struct ga_gp *g, const double *values);

#endif
