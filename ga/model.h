/* ga/model.h: the surrogate of model-guided breeding (ga/README.md, "Model-guided breeding"):
 * a Parzen density ratio over the decoded design space, the estimator of the Tree-structured
 * Parzen Estimator (Bergstra et al. 2011, as Optuna's TPE sampler builds it), fitted to every
 * evaluation so far and used to rank bred candidates. It is a pure function of the set of
 * evaluations it is given (not of their order) and of the caller's random generator; it keeps
 * no state between generations, so the GA's JSON state needs nothing of it. */
#ifndef GA_MODEL_H
#define GA_MODEL_H

#include <stddef.h>
#include <stdint.h>

#include "ga.h"
#include "rng.h"

/* One group of evaluations (the good ones, or the rest) as a mixture of product kernels: a
 * truncated Gaussian per real or integer variable on [0, 1], a categorical kernel per index
 * variable, plus one broad prior component. */
struct ga_parzen {
    size_t n, cap;  /* kernels (observations, then liars), without the prior */
    double *mu;     /* n * nvars: normalized position, or the index of a categorical */
    double *lognorm; /* n * nvars: log of the truncated Gaussian's normalizer (reals only) */
    double *sigma;  /* n * nvars: bandwidths */
};

struct ga_model {
    const struct ga_var *vars; /* borrowed from the GA */
    size_t nvars;
    double sigma_good, sigma_bad;
    struct ga_parzen good, bad;
    double *unit;              /* scratch: a design in normalized coordinates */
};

/* Fits the model to n evaluations: values (n * nvars, decoded), score and failed (n each).
 * The best successful ones form the good group (as many as Optuna's default gamma,
 * min(ceil(n / 10), 25), at least 1), each a mesh not seen in a better one (`mesh`: n * 32
 * bytes of SHA-256, used where `hasmesh`; both may be NULL); the other successes and every
 * failure form the bad group, so failures and timeouts lower the ratio where they happened. `extra` reserves room
 * for that many ga_model_lie calls. Returns 0, GA_ENOENT when nothing succeeded (the model
 * cannot say what is good), or GA_ENOMEM. On failure the model is empty and may be freed. */
int ga_model_fit(struct ga_model *m, const struct ga_var *vars, size_t nvars,
                 const double *values, const double *score, const uint8_t *failed,
                 const uint8_t *mesh, const uint8_t *hasmesh, size_t n, size_t extra);

void ga_model_free(struct ga_model *m);

/* The order every fit sees evaluations in: successes by score, then failures, ties by the
 * values, so a fit does not depend on the order of tells. idx gets n indices and needs room
 * for 2 * n (the sort's buffer). */
void ga_model_order(const double *values, const double *score, const uint8_t *failed,
                    size_t nvars, size_t n, size_t *idx);

/* log l(x) - log g(x): higher means more likely among the good evaluations than among the
 * others (the ranking that maximizes TPE's expected improvement). */
double ga_model_rank(struct ga_model *m, const double *values);

/* Adds values to the bad group as if it had been evaluated and found poor (Optuna's
 * "constant liar"), so candidates chosen for the same generation spread out instead of all
 * landing on one mode. At most `extra` times per fit; beyond that it does nothing. */
void ga_model_lie(struct ga_model *m, const double *values);

/* Draws a design from the good group's density (decoded values, not yet on the gene grid:
 * the caller encodes them). */
void ga_model_sample(const struct ga_model *m, struct ga_rng *rng, double *values);

/* Like ga_model_sample, but every variable from a kernel of its own (each drawn anew): the
 * per-variable draw of TPE's original, independent form, which recombines what different
 * good evaluations got right. */
void ga_model_sample_mix(const struct ga_model *m, struct ga_rng *rng, double *values);

#endif
