/* ga/ga.h: the genetic algorithm that tunes mesher parameters (paper section 4), as an
 * ask/tell object. It does no I/O and knows nothing of meshers, pools or sockets: the caller
 * asks for a generation of candidates, evaluates them anywhere, and tells the scores back.
 *
 * Scores are "lower is better"; an evaluation may also fail. A typical driver:
 *
 *     struct ga *ga = ga_new(&space, &cfg, seed, err, sizeof err);
 *     ga_seed_design(ga, defaults, err, sizeof err);     // optional, before the first ask
 *     while (ga_done(ga) == GA_RUNNING) {
 *         const struct ga_candidate *c; size_t n;
 *         ga_ask(ga, &c, &n);
 *         for (size_t i = 0; i < n; i++)
 *             if (!c[i].clone)                          // clones cost nothing: skip them
 *                 ga_tell(ga, i, score_of(c[i].values), failed, from_cache);
 *     }                                                 // the last tell of a generation
 *     ga_best(ga, values, &score);                      // breeds the next one
 *     ga_free(ga);
 *
 * Every function that can fail returns 0 or a negative GA_E* code, and when it takes
 * `char *err, size_t errlen` writes a message there (err may be NULL). */
#ifndef GA_GA_H
#define GA_GA_H

#include <errno.h>
#include <stddef.h>
#include <stdint.h>

#include <jansson.h>

/* Error codes follow libuv's convention: a negative errno value where errno has the word,
 * so a caller may pass them on as errno-style codes; a named code outside errno's range
 * (as libuv's UV_EOF is) where it has none. */
enum {
    GA_EINVAL = -EINVAL, /* a bad argument: out of range, unknown name, malformed state */
    GA_ENOMEM = -ENOMEM, /* allocation failed */
    GA_ENOENT = -ENOENT, /* nothing to return (no successful evaluation yet) */
    GA_ESTATE = -4000    /* the call does not fit the GA's state (told twice, seeded too late) */
};

/* A static string describing a GA_E* code. */
const char *ga_strerror(int code);

/* ---- the design space ---- */

enum ga_var_type {
    GA_REAL,        /* linear over [min, max] */
    GA_INT,         /* linear over [min, max], rounded to the nearest integer */
    GA_CATEGORICAL, /* an index 0 .. nvalues-1 into the caller's list of values */
    GA_BOOL         /* 0 or 1 */
};

#define GA_BITS_DEFAULT 8 /* paper: "8 bits were used for each design variable" */
#define GA_BITS_MAX 30

struct ga_var {
    const char *name;      /* copied by ga_new */
    enum ga_var_type type;
    double min, max;       /* GA_REAL, GA_INT (integers for GA_INT); ignored otherwise */
    unsigned nvalues;      /* GA_CATEGORICAL: number of values (>= 1, <= 2^bits) */
    unsigned bits;         /* gene width 1..GA_BITS_MAX; 0 means GA_BITS_DEFAULT */
};

struct ga_space {
    const struct ga_var *vars; /* copied by ga_new */
    size_t nvars;              /* >= 1 */
};

/* ---- the control settings (paper Table 1) ---- */

enum ga_selection {
    GA_ROULETTE,   /* paper's default: "converged more quickly" */
    GA_TOURNAMENT
};

enum ga_surrogate {
    GA_SURROGATE_PARZEN,
    GA_SURROGATE_GP
};

enum ga_acquisition {
    GA_ACQUISITION_POOL, /* the GP ranks the fixed pool, mean - GA_GP_KAPPA sd */
    GA_ACQUISITION_CLIMB /* each pick but the explore one climbs that bound from the pool's
                          * best (ga/README.md) */
};

enum ga_explore {
    GA_EXPLORE_UNIFORM, /* the explore pick among the pool's uniform designs */
    GA_EXPLORE_BASINS   /* in the untried basin the GP rates best (ga/README.md) */
};

enum ga_sweep {
    GA_SWEEP_CLIMB, /* a design of the incumbent's sweep, once picked, is climbed as any pick */
    GA_SWEEP_HOLD   /* the sweep keeps the incumbent's reals and integers: a local pick takes
                     * the sweep design the GP's posterior mean rates best, and no sweep
                     * design is climbed (ga/README.md) */
};

struct ga_config {
    size_t initial_population; /* size of generation 1 (>= 1) */
    size_t population;         /* parents kept and children bred per later generation (>= 1) */
    unsigned max_generations;  /* stop after this many generations, generation 1 included */
    double crossover;          /* probability pc that a pair is crossed over, in [0, 1] */
    double mutation;           /* per-bit flip probability pm, in [0, 1] */
    size_t converge_n;         /* converged when the best converge_n distinct successful */
    double converge_tol;       /*   scores lie within converge_tol; converge_n 0 disables */
    size_t max_iterations;     /* stop once this many meshes were generated; 0 = no limit */
    enum ga_selection selection;
    unsigned tournament_size;  /* GA_TOURNAMENT only, >= 1 */
    /* Beyond the paper (see ga/README.md); both 0 give the paper's algorithm. */
    int stratified;            /* generation 1's random part is a Latin hypercube per gene */
    unsigned clone_retries;    /* a bred child repeating a known set gets one random bit
                                * flipped, up to this many times, before it is a clone */
    /* Beyond the paper: model-guided breeding (ga/README.md). Each later generation breeds
     * guided * population candidates (children of the parents and draws from the model) and
     * keeps the population that a Parzen density ratio fitted to every evaluation so far
     * ranks best. 0 gives the paper's breeding. */
    unsigned guided;
    /* What ranks the guided pool: GA_SURROGATE_GP (the Gaussian process of ga/gp.c, the
     * guided preset's) or GA_SURROGATE_PARZEN (the density ratio of ga/model.c, 0: also what
     * a state or job spec written before the setting existed gets). */
    enum ga_surrogate surrogate;
    /* How the GP's picks are found: GA_ACQUISITION_CLIMB (the guided preset's) or
     * GA_ACQUISITION_POOL (0: also what a state or job spec written before the setting
     * existed gets). Nothing without the GP. */
    enum ga_acquisition acquisition;
    /* The endgame (ga/README.md, "Measured on Gmsh and not made the default"): the share of
     * max_iterations, in [0, 0.9], at the end of the budget whose picks all refine the best
     * evaluations of the best few basins (a climb of the GP's mean - 1 sd kept near each).
     * 0, also what a state or job spec written before the setting existed gets: off. Only
     * with the climbed acquisition and a budget. */
    double endgame;
    /* Where the explore pick of a generation goes while exploring (the first
     * 2 * initial_population meshes): GA_EXPLORE_BASINS, the best-rated combination of
     * categorical and bool values no evaluation has yet, at the incumbent's reals and
     * integers; GA_EXPLORE_UNIFORM (0, also what older states and specs get) the best of the
     * pool's uniform designs. Only with the GP. */
    enum ga_explore explore;
    /* Non-zero: the climb of a local pick keeps its reals and integers within one fitted
     * length scale of the incumbent (a trust region). 0, also what older states get: off. */
    int trust_region;
    /* How the incumbent's categorical sweep is meshed: GA_SWEEP_CLIMB (0, the guided
     * preset's, also what a state or job spec written before the setting existed gets)
     * climbs its designs as any pick; GA_SWEEP_HOLD compares the other categorical and bool
     * values at the incumbent's reals and integers (measured and not made the default,
     * ga/README.md). Only with the climbed acquisition. */
    enum ga_sweep sweep;
    /* Non-zero: a candidate predicted to give a mesh already made is not meshed. Two
     * evaluations of this run that gave the same mesh and differ only in some categoricals
     * and bools make those inert where the other categoricals and bools are as theirs, so a
     * candidate that differs from an evaluation only in inert ones is such a clone. 0, also
     * what a state or job spec written before the setting existed gets: off. */
    int inert;
    /* Non-zero: the climb of each global pick (not the local nor the explore one) starts
     * clipped into, and stays within, the box of the reals and integers of the run's five
     * best evaluations, widened by this share of each range on both sides; categoricals and
     * bools stay free. In [0, 1]; 0, also what a state or job spec written before the setting
     * existed gets: off. */
    double global_box;
};

/* Fills cfg with the paper's "fast", "medium" or "slow" settings (Table 1), roulette
 * selection, tournament size 2 and this project's stratified / clone_retries defaults
 * (guided 0), or with "guided": model-guided breeding ranked by the Gaussian process,
 * 10 initial individuals, 4 per later generation, a budget of 90 meshes and no convergence
 * stop (ga/README.md says why).
 * Returns GA_EINVAL for any other name. Every field may be overridden afterwards. */
int ga_config_preset(const char *name, struct ga_config *cfg);

/* ---- the GA ---- */

struct ga;

/* Returns a new GA over a copy of `space` and `cfg`, or NULL with a message in err.
 * The same seed and the same told scores give the same candidates on any machine. */
struct ga *ga_new(const struct ga_space *space, const struct ga_config *cfg, uint64_t seed,
                  char *err, size_t errlen);

void ga_free(struct ga *ga);

/* Tells the GA, before the first ga_ask, an evaluation made elsewhere (another job, another
 * project) of the same space, already scored under this job's metric; `values` as for
 * ga_seed_design (copied). It trains the model of guided breeding from generation 1 and
 * makes the values known: a candidate equal to it is a GA_CLONE_HISTORY with this score
 * (and from then on counts as this job's result, ga_best included). It does not count
 * against max_iterations, is not a mesh of this job, is never best or part of the
 * convergence test unless a candidate repeats it. Observing values already observed keeps
 * the first observation. GA_ESTATE after the first ask; GA_EINVAL for values outside the
 * space or a score that is not finite without `failed`. */
int ga_observe(struct ga *ga, const double *values, double score, int failed, char *err,
               size_t errlen);

/* Puts a given design into generation 1 (in place of a random individual), e.g. the
 * mesher's defaults so the result is never worse than the default mesh. `values` holds
 * space.nvars values in the decoded form (categoricals and bools as indices); it is copied
 * and evaluated exactly as given, while its chromosome is the nearest encoding. Only before
 * the first ga_ask; at most initial_population designs. */
int ga_seed_design(struct ga *ga, const double *values, char *err, size_t errlen);

enum ga_clone {
    GA_CLONE_NONE = 0, /* new parameters: the caller must evaluate and tell it */
    GA_CLONE_HISTORY,  /* evaluated in an earlier generation: score and failed are set */
    GA_CLONE_SIBLING   /* same parameters as the earlier candidate `clone_of` of this
                        * generation: its score arrives when that one is told */
};

struct ga_candidate {
    const double *values;  /* nvars decoded values; borrowed, see ga_ask */
    enum ga_clone clone;   /* non-zero: do not evaluate, do not tell */
    size_t clone_of;       /* GA_CLONE_SIBLING: index of the original in this generation */
    int seeded;            /* came from ga_seed_design */
    int told;              /* score and failed are known */
    int failed;
    double score;
};

/* The candidates of the current generation. Borrowed: valid until the tell that completes
 * the generation, or ga_free. When the GA is done, *n is 0. The candidates stay in place
 * until the generation is complete, so asking again returns the same ones with the told
 * fields updated. A first generation made only of clones (every candidate observed) needs
 * no tell: asking again completes it and returns the next one. */
int ga_ask(struct ga *ga, const struct ga_candidate **cands, size_t *n);

/* Reports the evaluation of candidate `index` of the current generation, in any order.
 * `score` must be finite unless `failed`. `external` says the score was not produced by a
 * new mesh but found elsewhere (the cross-job cache): it enters the history like any
 * evaluation but does not count against max_iterations. The tell that completes the
 * generation selects the next parents and breeds the next generation (generations made only
 * of clones are completed at once), or stops the GA. Telling a clone or telling twice is
 * GA_ESTATE. */
int ga_tell(struct ga *ga, size_t index, double score, int failed, int external,
            char *err, size_t errlen);

/* ga_tell with the identity of the mesh that was scored: `mesh_sha256` is the worker's
 * "mesh_sha256" (64 lowercase hex digits; copied), or NULL when unknown or failed. The
 * convergence test counts distinct meshes: parameter sets that produced the same mesh are
 * one score there, not several. GA_EINVAL for a malformed hash. */
int ga_tell_mesh(struct ga *ga, size_t index, double score, int failed, int external,
                 const char *mesh_sha256, char *err, size_t errlen);

enum ga_stop {
    GA_RUNNING = 0,
    GA_CONVERGED,       /* the best converge_n scores of distinct parameter sets (of distinct
                         * meshes where ga_tell_mesh gave one) lie within converge_tol */
    GA_MAX_GENERATIONS,
    GA_MAX_ITERATIONS   /* the meshes generated reached max_iterations; a generation that
                         * would exceed it is cut to the remaining budget, so a run told
                         * only new meshes (external 0) ends at exactly max_iterations */
};

/* GA_RUNNING, or why the GA stopped. Checked at the end of each generation, in the order
 * above when several hold. */
enum ga_stop ga_done(const struct ga *ga);
const char *ga_stop_name(enum ga_stop stop);

/* Copies the best successful evaluation so far into values (nvars doubles) and *score
 * (either may be NULL). Failed evaluations are never best, nor observations no candidate
 * repeated; ties go to the earliest.
 * Returns GA_ENOENT when nothing has succeeded yet. */
int ga_best(const struct ga *ga, double *values, double *score);

struct ga_stats {
    unsigned generation;   /* 1-based number of the current (or last) generation */
    size_t meshes;         /* evaluations told with external == 0 */
    size_t external;       /* evaluations told with external != 0 */
    size_t clones;         /* candidates that were clones (history or sibling) */
    size_t failures;       /* failed evaluations in the history */
    size_t history;        /* distinct parameter sets evaluated (observations only once
                            * a candidate repeated them) */
    size_t observed;       /* evaluations given by ga_observe and kept */
};

void ga_stats(const struct ga *ga, struct ga_stats *out);

/* The number of design variables (the length of every values array). */
size_t ga_nvars(const struct ga *ga);

/* ---- breeding elsewhere ----
 * By default building a generation happens inside the call that needs it: the first ga_ask
 * builds generation 1, and the tell that completes a generation selects the parents and breeds
 * the next (guided breeding fits its model then, milliseconds). A caller that must not block
 * there (an event loop) defers it: the completing tell then only records the result, ga_ask
 * builds nothing, and the caller runs ga_breed_next when ga_breed_due says so, on any thread,
 * while nothing else touches this GA. Same seed, same tells: the same candidates, results and
 * state (ga_to_json) as inline; the mode itself is not part of the state. Save a started GA's
 * state while no breed is due: ga_from_json refuses a complete generation left unbred. */

/* Turns deferred building on (on != 0) or off. Off by default and after ga_from_json. */
void ga_defer_breeding(struct ga *ga, int on);

/* Whether a generation is waiting to be built: generation 1 before the first one, or the next
 * one once the current is complete and was asked or told (a first generation made only of
 * clones needs one ask, as inline). Then ga_ask returns GA_ESTATE with *n 0. Inline, only a
 * complete generation of clones asked once is ever due (the next ga_ask would build). */
int ga_breed_due(const struct ga *ga);

/* Builds what ga_breed_due says is due, exactly as the inline ask or tell would have: selects
 * the survivors, decides whether the GA stops (ga_done), breeds the next generation (again
 * while a bred generation is made only of clones). The candidates ga_ask returned before are
 * no longer valid. GA_ESTATE when nothing is due. Touches nothing but `ga`: safe on another
 * thread while the caller leaves this GA alone (no other ga_* call on it, reading included). */
int ga_breed_next(struct ga *ga);

/* ---- resumable state (ga/json.c) ---- */

/* Returns a new reference to the whole state: space, config, random generator, parents, the
 * current generation with what has been told, history and counters. NULL on ENOMEM. */
json_t *ga_to_json(const struct ga *ga);

/* Returns a new GA from a state made by ga_to_json (borrowed), or NULL with a message. It
 * continues exactly as the original would have: same candidates, same results. */
struct ga *ga_from_json(const json_t *state, char *err, size_t errlen);

/* ---- the state in parts, for a caller that saves it often ----
 * The history is the only part of the state that grows with the run (the rest is bounded by
 * the space and the population), and it is append-only but for one change: an observation
 * (ga_observe) that a candidate repeats loses its "observed" flag. A caller that checkpoints
 * at every generation stores the entries apart and writes each one once: ga_to_json_head is
 * the state without them ("history_length" says how many it has), ga_history_json one entry
 * as ga_to_json writes it, ga_history_changes the entries written before that have changed.
 * ga_from_json_history reads the parts back into the GA ga_from_json would give. */

/* ga_to_json without the "history" entries, with their number as "history_length". */
json_t *ga_to_json_head(const struct ga *ga);

/* The number of history entries (what "history_length" of the head says). */
size_t ga_history_length(const struct ga *ga);

/* History entry h (< ga_history_length) as an element of ga_to_json's "history": a new
 * reference, NULL on ENOMEM or when there is no such entry. */
json_t *ga_history_json(const struct ga *ga, size_t h);

/* The indices of the history entries that changed since the GA was made (ga_new or a read
 * from JSON), in the order they changed, each at most once: *n of them, borrowed (read them
 * before the next ga_observe, which may move them; an ask, tell or breed only appends). An
 * entry of index >= what the caller last saved needs no rewrite: it is saved whole. Allocates
 * nothing: room for every observation's change is kept as it is added. */
const size_t *ga_history_changes(const struct ga *ga, size_t *n);

/* A GA from a head (ga_to_json_head) and its entries, `history` an array of exactly
 * "history_length" elements of ga_history_json (both borrowed); with `history` NULL or empty,
 * also from a whole state (ga_to_json), so states saved before the history was stored apart
 * still read. A missing, extra or malformed entry is an error with a message, never a
 * shortened history. */
struct ga *ga_from_json_history(const json_t *state, const json_t *history, char *err,
                                size_t errlen);

#endif
