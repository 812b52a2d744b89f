/* ga/ga_int.h: the layout of struct ga, shared by ga/ga.c (the algorithm's loop), ga/breed.c
 * (building generations), ga/history.c (its clone lookup) and ga/json.c (its serialization)
 * and by nothing else, as SQLite's sqliteInt.h is. Users see only ga.h. */
#ifndef GA_GA_INT_H
#define GA_GA_INT_H

#include <stddef.h>
#include <stdint.h>

#include "ga.h"
#include "rng.h"

/* Individuals in flat arrays: individual i has genes[i*nbits ..] and values[i*nvars ..]. */
struct ga_group {
    size_t n, cap;
    uint8_t *genes;
    double *values;
    double *score;
    int *failed;
};

struct ga {
    struct ga_var *vars; /* owned copies, names included */
    struct ga_space space;
    struct ga_config cfg;
    size_t nvars, nbits;

    struct ga_rng rng;
    int started;         /* generation 1 has been built (first ga_ask) */
    int defer_breeding;  /* ga_defer_breeding: tells and asks leave building to ga_breed_next */
    int fresh;           /* ga_breed_next built the current generation; no ask or tell since */
    enum ga_stop stop;
    unsigned generation; /* 1-based; 0 before start */

    double *seeds;       /* nseeds * nvars designs waiting for generation 1 */
    size_t nseeds;

    struct ga_group parents;
    struct ga_group spare;          /* the next parents while they are being chosen */
    struct ga_group gen;            /* the current generation; gen.values back cand */
    struct ga_candidate *cand;      /* gen.n public views, score/failed mirrored here */
    size_t untold;                  /* candidates of gen whose score is not known yet */

    /* Every distinct parameter set told, in order, with a hash index over the values. */
    size_t nhist, histcap;
    double *hvalues;
    double *hscore;
    uint8_t *hfailed, *hexternal;
    uint8_t *hprior;                /* from ga_observe and not repeated by a candidate yet */
    uint8_t *hmesh;                 /* nhist * 32: the mesh's SHA-256 when hhasmesh */
    uint8_t *hhasmesh;
    size_t *table;                  /* tablecap slots of history indices, SIZE_MAX free */
    size_t tablecap;
    size_t best;                    /* history index, SIZE_MAX when none */
    /* The history indices whose entry changed since the GA was made or read, in order: an
     * observation adopted (ga_history_changes). Room for every prior entry is reserved as it
     * is added, so an adoption never allocates. Not part of the state. */
    size_t *changed;
    size_t nchanged, changedcap;

    size_t meshes, external, clones, failures;
    size_t observed;                /* ga_observe calls kept */
    size_t priors;                  /* history entries with hprior set */

    size_t *order;                  /* scratch for survivor selection */
    double *scratch;                /* scratch: fitness, convergence scores */
    double *topn;                   /* scratch: the converge_n best scores */
    size_t *topidx;                 /* scratch: their history indices */
    double *child_values;           /* scratch: a child's values while avoiding clones */
    uint8_t *children;              /* scratch: the two chromosomes of a crossover */
};

/* Allocates a GA for a validated copy of space and cfg with empty state. */
struct ga *ga_alloc(const struct ga_space *space, const struct ga_config *cfg,
                    char *err, size_t errlen);

/* Appends a told evaluation to the history (values not already present). `prior`: an
 * observation from elsewhere (ga_observe): not a failure of this job, never best. `mesh` is
 * the 32-byte SHA-256 of the mesh, or NULL. */
int ga_history_add(struct ga *ga, const double *values, double score, int failed,
                   int external, int prior, const uint8_t *mesh);

/* Makes prior history entry h this job's own (a candidate repeated it): it may now be best
 * and counts in failures and convergence. */
void ga_history_adopt(struct ga *ga, size_t h);

/* The history index of values, or SIZE_MAX. */
size_t ga_history_find(const struct ga *ga, const double *values);

/* Whether two value vectors are the same parameter set (== per value, so -0.0 is 0.0). */
int ga_history_same(const double *a, const double *b, size_t n);

/* Marks gen's candidate views from gen's arrays, computing clones against the history and
 * earlier siblings (used when a generation is built, not when it is restored). */
void ga_mark_clones(struct ga *ga);

/* Points cand[i].values at gen.values and counts untold. */
void ga_link_candidates(struct ga *ga);

/* ga/breed.c: builds generation 1 (seeds, then a stratified or pairwise-covering random
 * part, or guided picks when observations exist) into gen, and the next generation from the
 * survivors by the paper's breeding or by guided picks. Both end with the candidates marked
 * and linked, cut to the mesh budget left. */
void ga_build_initial(struct ga *ga);
void ga_breed(struct ga *ga);

/* Writes a printf-style message into err when err is not NULL; returns code. */
int ga_error(char *err, size_t errlen, int code, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

#endif
