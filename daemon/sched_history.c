/* sched_history.c: what a new job's GA learns before its first generation (scheduler.h): the
 * store's evaluations of the same geometry, adapter and mesher version, re-scored under the
 * job's metric and told to the GA as observations, and the best parameter sets of earlier jobs
 * the submission names in warm_start and the spec's start designs, seeded into generation 1.
 * Not for resumed GAs: their checkpoint already holds all of it.
 */
#include "scheduler.h"

#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../ga/ga.h"
#include "../mesh/metric.h"
#include "../proto/jobspec.h"
#include "eval_cause.h"
#include "sched_int.h"

/* Bounds on what a job learns from (README, "History that teaches"): the newest HISTORY_SCAN
 * evaluations below its horizon are read; of those that fit its space, the HISTORY_BEST best by
 * score and the HISTORY_FAILURES newest failures are observed. Enough to train the model and
 * mark the known region, small enough that reading it costs a job start well under a second. */
#define HISTORY_SCAN 10000
#define HISTORY_BEST 2000
#define HISTORY_FAILURES 500

struct observation {
    int64_t id;
    double score; /* under the job's metric; unused when failed */
    int failed;
    double *values;
};

struct history_walk {
    struct sched_job *job;
    struct observation *obs;
    size_t n, cap;
    int nomem;
};

/* One stored evaluation: kept if it is a point of this job's space, i.e. its parameters decode
 * into the variables' ranges and encode back to the very clone key it is stored under. The key
 * test is what makes the fixed parameters, the oversize limit and the region definitions equal:
 * an observation is exactly an evaluation a candidate of this job would have found. */
static int history_row(const struct store_eval *e, void *data)
{
    struct history_walk *w = data;
    struct sched_job *j = w->job;
    struct observation *o;
    double x[JOBSPEC_MAX_VARIABLES];
    char key[65], err[256];
    struct metric_score sc;

    if (jobspec_values_from_params(j->spec, e->params, j->metric.size, 0, x) != 0 ||
        sched_values_key(j, x, key, err, sizeof err) != 0 || strcmp(key, e->clone_key) != 0)
        return 0;
    /* Statistics of an older version lack terms the metric now scores (mesh/metric.h): they
     * would teach the model that unresolved meshes are good. */
    if (e->status == STORE_EVAL_OK && e->stats.version < METRIC_STATS_VERSION)
        return 0;
    /* Nor does a stored failure whose reason shows an accident (eval_cause.h): it says nothing
     * about the parameters, and the job meshes them again when it meets them. */
    if (e->status == STORE_EVAL_FAILED && eval_reason_environmental(e->reason))
        return 0;
    if (e->status == STORE_EVAL_OK) {
        metric_score(&e->stats, &j->metric, &sc);
        if (!isfinite(sc.total))
            return 0;
    }
    if (w->n == w->cap) {
        size_t nc = w->cap ? 2 * w->cap : 256;
        struct observation *no = realloc(w->obs, nc * sizeof(*no));
        if (!no) {
            w->nomem = 1;
            return 0;
        }
        w->obs = no;
        w->cap = nc;
    }
    o = &w->obs[w->n];
    if (!(o->values = malloc(j->nvars * sizeof(double)))) {
        w->nomem = 1;
        return 0;
    }
    memcpy(o->values, x, j->nvars * sizeof(double));
    o->id = e->id;
    o->failed = e->status != STORE_EVAL_OK;
    o->score = o->failed ? 0 : sc.total;
    w->n++;
    return 0;
}

/* Successes before failures; successes by score, then id; failures newest first. A total
 * order on distinct ids, so the selection does not depend on the sort. */
static int observation_rank(const void *pa, const void *pb)
{
    const struct observation *a = pa, *b = pb;
    if (a->failed != b->failed)
        return a->failed - b->failed;
    if (!a->failed && a->score != b->score)
        return a->score < b->score ? -1 : 1;
    if (a->failed)
        return (a->id < b->id) - (a->id > b->id);
    return (a->id > b->id) - (a->id < b->id);
}

static int observation_by_id(const void *pa, const void *pb)
{
    const struct observation *a = *(struct observation *const *)pa;
    const struct observation *b = *(struct observation *const *)pb;
    return (a->id > b->id) - (a->id < b->id);
}

/* Tells the GA the job's history, once, before its first ask. Best effort: a store error or a
 * lack of memory leaves the GA to start from nothing, as it did before it could learn. The
 * observations go in by id, the same ones in the same order on every run of the job, so a job
 * rebuilt after a restart (no checkpoint yet) continues exactly. */
void sched_history_observe(struct sched_job *j)
{
    struct history_walk w = {j, NULL, 0, 0, 0};
    struct observation **sel = NULL;
    size_t i, nok = 0, keep, nfail;
    struct ga_stats gs;
    char err[512];
    int rc;

    if (j->history_done || !j->fresh_ga || j->study)
        return;
    j->history_done = 1;
    if (j->history_before <= 1)
        return;
    rc = store_eval_history(j->s->store, j->hash, j->ad->name, j->ad->version,
                            j->history_before, HISTORY_SCAN, history_row, &w, err, sizeof err);
    if (rc != 0 || w.nomem) {
        fprintf(stderr, "meshtuned: job %" PRId64 ": history not observed: %s\n", j->id,
                rc ? err : "out of memory");
        goto out;
    }
    if (w.n == 0)
        goto out; /* nothing fits (qsort must not be handed a NULL array) */
    qsort(w.obs, w.n, sizeof(*w.obs), observation_rank);
    while (nok < w.n && !w.obs[nok].failed)
        nok++;
    keep = nok < HISTORY_BEST ? nok : HISTORY_BEST;
    nfail = w.n - nok < HISTORY_FAILURES ? w.n - nok : HISTORY_FAILURES;
    if (!(sel = malloc((keep + nfail + 1) * sizeof(*sel)))) {
        fprintf(stderr, "meshtuned: job %" PRId64 ": history not observed: out of memory\n",
                j->id);
        goto out;
    }
    for (i = 0; i < keep; i++)
        sel[i] = &w.obs[i];
    for (i = 0; i < nfail; i++)
        sel[keep + i] = &w.obs[nok + i];
    qsort(sel, keep + nfail, sizeof(*sel), observation_by_id);
    for (i = 0; i < keep + nfail; i++)
        if (ga_observe(j->ga, sel[i]->values, sel[i]->score, sel[i]->failed, err,
                       sizeof err) != 0)
            fprintf(stderr, "meshtuned: job %" PRId64 ": evaluation %" PRId64
                    " not observed: %s\n", j->id, sel[i]->id, err);
    ga_stats(j->ga, &gs);
    j->observed = gs.observed;
    if (store_job_set_observed(j->s->store, j->id, (int64_t)j->observed, err, sizeof err) != 0) {
        /* What job.get reports of it; written before the job goes on. */
        j->observed_pending = 1;
        sched_job_pause(j, "cannot record what the job learnt from the history", err);
    }
out:
    free(sel);
    for (i = 0; i < w.n; i++)
        free(w.obs[i].values);
    free(w.obs);
}

/* The best parameter set of earlier job `id`, as this job's GA values (clamped into its
 * ranges; a variable the earlier job did not have, or a value it cannot take, at this job's
 * default). `where` names the field in messages. */
static int warm_start_values(struct sched_job *j, json_int_t id, const char *where, double *x,
                             char *err, size_t errlen)
{
    struct store *st = j->s->store;
    const char *state, *adapter;
    struct store_eval e = {0};
    json_t *row = NULL;
    char serr[256];
    double size;
    int rc = store_job_summary(st, id, &row, serr, sizeof serr);

    if (rc == STORE_ENOTFOUND) {
        snprintf(err, errlen, "%s: no job %" JSON_INTEGER_FORMAT, where, id);
        return SCHED_EINVAL;
    }
    if (rc != 0) {
        snprintf(err, errlen, "%s: job %" JSON_INTEGER_FORMAT ": %s", where, id, serr);
        return SCHED_ESTORE;
    }
    state = json_string_value(json_object_get(row, "state"));
    adapter = json_string_value(json_object_get(row, "adapter"));
    rc = SCHED_EINVAL;
    if (!adapter || strcmp(adapter, j->ad->name) != 0) {
        snprintf(err, errlen, "%s: job %" JSON_INTEGER_FORMAT " used adapter '%s', this job '%s'",
                 where, id, adapter ? adapter : "?", j->ad->name);
    } else if (!state || !strcmp(state, "queued") || !strcmp(state, "running")) {
        /* Its best may still change: a job resumed before its first checkpoint would then
         * start from another design than it did the first time. */
        snprintf(err, errlen, "%s: job %" JSON_INTEGER_FORMAT " is still %s; start from it "
                 "when it has finished", where, id, state ? state : "?");
    } else if (!json_is_integer(json_object_get(row, "best_eval"))) {
        snprintf(err, errlen, "%s: job %" JSON_INTEGER_FORMAT " has no successful evaluation",
                 where, id);
    } else if ((rc = store_eval_get(st, json_integer_value(json_object_get(row, "best_eval")),
                                    &e, serr, sizeof serr)) != 0) {
        snprintf(err, errlen, "%s: job %" JSON_INTEGER_FORMAT ": %s", where, id, serr);
        rc = SCHED_ESTORE;
    } else {
        /* Its relative lengths as fractions of its own target size: what worked on the last
         * variant, scaled to this one's. */
        size = json_number_value(json_object_get(
            json_object_get(json_object_get(row, "spec"), "metric"), "size"));
        rc = jobspec_values_from_params(j->spec, e.params, size, 1, x) < 0 ? SCHED_EINVAL : 0;
        if (rc)
            snprintf(err, errlen, "%s: job %" JSON_INTEGER_FORMAT ": its best parameters are "
                     "not an object", where, id);
    }
    store_eval_clear(&e);
    json_decref(row);
    return rc;
}

/* The designs seeded into generation 1 so far, in order: a start repeating one is left out. */
struct seeded {
    double *values; /* n x nvars */
    size_t n, cap, nvars;
};

static int seeded_has(const struct seeded *sd, const double *x)
{
    for (size_t i = 0; i < sd->n; i++) {
        size_t k = 0;
        while (k < sd->nvars && sd->values[i * sd->nvars + k] == x[k])
            k++;
        if (k == sd->nvars)
            return 1;
    }
    return 0;
}

static void seeded_add(struct seeded *sd, const double *x)
{
    if (sd->n < sd->cap)
        memcpy(&sd->values[sd->n++ * sd->nvars], x, sd->nvars * sizeof *x);
}

/* Seeds generation 1 with the best of each job in the spec's warm_start, after the defaults:
 * the design-iteration case, where the next variant of a part starts from what worked for
 * the last one. */
static int warm_start(struct sched_job *j, struct seeded *sd, char *err, size_t errlen)
{
    const json_t *list = json_object_get(j->spec, "warm_start");
    double x[JOBSPEC_MAX_VARIABLES];
    char where[48], gerr[256];
    size_t i;
    json_t *v;
    int rc;

    if (j->study && json_array_size(list) > 0) {
        snprintf(err, errlen, "warm_start: a study has no generations to seed");
        return SCHED_EINVAL;
    }
    json_array_foreach(list, i, v) {
        snprintf(where, sizeof where, "warm_start[%zu]", i);
        if ((rc = warm_start_values(j, json_integer_value(v), where, x, err, errlen)) != 0)
            return rc;
        if (ga_seed_design(j->ga, x, gerr, sizeof gerr) != 0) {
            snprintf(err, errlen, "%s: %s (the defaults and %zu earlier jobs are seeded into "
                     "an initial population of %" JSON_INTEGER_FORMAT ")", where, gerr,
                     json_array_size(list),
                     json_integer_value(json_object_get(json_object_get(j->spec, "ga"),
                                                        "initial_population")));
            return SCHED_EINVAL;
        }
        seeded_add(sd, x);
    }
    return 0;
}

/* Seeds the spec's start designs after the warm starts (proto/PROTOCOL.md, job.submit).
 * They are advice, so nothing here fails the job: a start equal to a design already seeded
 * is left out (generation 1 would only clone it), and the starts stop where generation 1
 * is full. */
static void starts_seed(struct sched_job *j, struct seeded *sd)
{
    const json_t *list = json_object_get(j->spec, "starts");
    json_int_t room = json_integer_value(
        json_object_get(json_object_get(j->spec, "ga"), "initial_population"));
    double x[JOBSPEC_MAX_VARIABLES];
    char gerr[256];
    size_t i;
    json_t *v;

    json_array_foreach(list, i, v) {
        if ((json_int_t)sd->n >= room)
            return;
        if (jobspec_start_values(j->spec, v, x) < 0 || seeded_has(sd, x))
            continue;
        /* Clamped into the space and with room left, so the GA takes it; should it not, the
         * job goes on without the rest, as it would without starts. */
        if (ga_seed_design(j->ga, x, gerr, sizeof gerr) != 0)
            return;
        seeded_add(sd, x);
    }
}

int sched_seed_designs(struct sched_job *j, char *err, size_t errlen)
{
    struct seeded sd = {.nvars = j->nvars};
    double x[JOBSPEC_MAX_VARIABLES];
    int rc;

    if (!j->ga)
        return warm_start(j, &sd, err, errlen); /* a study: refuses warm starts */
    sd.cap = 1 + json_array_size(json_object_get(j->spec, "warm_start")) +
             json_array_size(json_object_get(j->spec, "starts"));
    if (!(sd.values = calloc(sd.cap, j->nvars * sizeof *sd.values)))
        return SCHED_ENOMEM;
    /* job_build seeded the defaults when they have a design (the same rule as here). */
    if (jobspec_default_values(j->spec, x) >= 0)
        seeded_add(&sd, x);
    if ((rc = warm_start(j, &sd, err, errlen)) == 0)
        starts_seed(j, &sd);
    free(sd.values);
    return rc;
}
