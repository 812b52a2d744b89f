/* sched_eval.c: a job's generations (scheduler.h): the GA's candidates (or a study's grid) as
 * slots, their clone keys and lookups in the store, results told back to the GA with a
 * checkpoint at every generation boundary, and the loop that brings a job forward as far as it
 * goes without a worker. The reference evaluation is sched_reference.c's, the pool side
 * sched_dispatch.c's, the end of a job sched_finish.c's. See scheduler.c for why a restarted
 * daemon resumes exactly.
 */
#include "scheduler.h"

#include <assert.h>
#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../ga/ga.h"
#include "../mesh/metric.h"
#include "../mesh/metric_json.h"
#include "../mesh/sweep_json.h"
#include "../proto/jobspec.h"
#include "../proto/jobspec_area.h"
#include "../proto/studyspec.h"
#include "../util/array.h"
#include "clone_key.h"
#include "eval_cause.h"
#include "sched_int.h"

int sched_history_delta(const struct ga *ga, size_t saved, size_t changes_saved,
                        struct store_history *h, int64_t **seqs)
{
    size_t n = ga_history_length(ga), nc, k = 0;
    const size_t *ch = ga_history_changes(ga, &nc);
    json_t *appended = json_array(), *changed = json_array();
    int ok = appended && changed;

    *seqs = nc > changes_saved ? malloc((nc - changes_saved) * sizeof **seqs) : NULL;
    ok = ok && (*seqs || nc <= changes_saved);
    for (size_t c = changes_saved; ok && c < nc; c++)
        if (ch[c] < saved) {
            (*seqs)[k++] = (int64_t)ch[c];
            ok = json_array_append_new(changed, ga_history_json(ga, ch[c])) == 0;
        }
    for (size_t e = saved; ok && e < n; e++)
        ok = json_array_append_new(appended, ga_history_json(ga, e)) == 0;
    *h = (struct store_history){(int64_t)saved, appended, changed, *seqs};
    if (!ok) {
        json_decref(appended);
        json_decref(changed);
        free(*seqs);
        *seqs = NULL;
        *h = (struct store_history){0, NULL, NULL, NULL};
        return SCHED_ENOMEM;
    }
    return 0;
}

void sched_history_delta_free(struct store_history *h, int64_t *seqs)
{
    json_decref((json_t *)h->appended);
    json_decref((json_t *)h->changed);
    free(seqs);
}

int sched_checkpoint(struct sched_job *j, char *err, size_t errlen)
{
    /* The GA is the thread's while it is bred (sched_breed.c), and holds no checkpointable
     * state until then: every caller waits for the breed. */
    assert(!j->breeding);
    /* A study's "checkpoint" only records how far it got (and its best): resuming needs
     * nothing but the spec and the store. */
    json_t *state = j->study ? json_pack("{s:I}", "study_points_told", (json_int_t)j->study->told)
                             : ga_to_json_head(j->ga);
    struct store_history h = {0, NULL, NULL, NULL};
    int64_t *seqs = NULL;
    struct ga_stats gs;
    int rc;
    sched_job_stats(j, &gs);
    if (!state || (!j->study && sched_history_delta(j->ga, j->ckpt_history, j->ckpt_changes,
                                                    &h, &seqs) != 0)) {
        snprintf(err, errlen, "out of memory");
        rc = SCHED_ENOMEM;
    } else {
        rc = store_job_checkpoint_history(j->s->store, j->id, (int)gs.generation, state,
                                          j->study ? NULL : &h,
                                          j->best_eval < 0 ? 0 : j->best_eval,
                                          isfinite(j->best_score) ? j->best_score : NAN, err,
                                          errlen);
        if (rc == 0 && !j->study) {
            /* Only a commit moves what the store holds: a refused write is written whole next
             * time. */
            j->ckpt_history = ga_history_length(j->ga);
            ga_history_changes(j->ga, &j->ckpt_changes);
        }
    }
    if (rc < 0)
        fprintf(stderr, "meshtuned: job %" PRId64 ": checkpoint failed: %s\n", j->id, err);
    sched_history_delta_free(&h, seqs);
    json_decref(state);
    return rc;
}

static void slots_clear(struct sched_job *j)
{
    size_t i;
    for (i = 0; i < j->nslots; i++) {
        free(j->slots[i].values);
        json_decref(j->slots[i].params);
    }
    free(j->slots);
    j->slots = NULL;
    j->nslots = 0;
}

/* A study's whole grid as one generation of slots (once: after that there is nothing more). */
static int study_slots_load(struct sched_job *j, char *err, size_t errlen)
{
    size_t i, n = j->study->n;
    j->slots_generation = 1;
    if (j->study->told >= n)
        return 0;
    if (!(j->slots = calloc(n, sizeof(*j->slots)))) {
        snprintf(err, errlen, "out of memory for %zu study points", n);
        return SCHED_ENOMEM;
    }
    j->nslots = n;
    for (i = 0; i < n; i++) {
        struct slot *sl = &j->slots[i];
        if (!(sl->values = malloc(2 * sizeof(double)))) {
            snprintf(err, errlen, "out of memory for %zu study points", n);
            return SCHED_ENOMEM;
        }
        if (studyspec_point(j->spec, i, sl->values) != 0) {
            snprintf(err, errlen, "study point %zu is not in the spec's grid", i);
            return SCHED_EINVAL;
        }
        sl->state = SLOT_LOOKUP;
    }
    return 0;
}

/* The evaluations a job has used of its max_iterations: every candidate told to the GA (meshed
 * now or found in the store, README "A cached evaluation counts"), plus the reference when it
 * is an evaluation of its own. */
static size_t budget_used(const struct sched_job *j)
{
    struct ga_stats gs;
    sched_job_stats(j, &gs);
    return gs.meshes + (size_t)j->ref_counted;
}

/* The GA cuts its last generation to what it was told; the daemon's count also holds a
 * reference that is not the seeded defaults, which the GA never sees. So the daemon keeps the
 * limit itself: the first candidates of the generation (by index, so the cut is the same
 * whatever the store holds or the workers' timing) up to the limit are evaluated, the rest
 * never are, and the job ends there. */
static void slots_apply_budget(struct sched_job *j)
{
    json_int_t max = json_integer_value(
        json_object_get(json_object_get(j->spec, "ga"), "max_iterations"));
    size_t used, i;

    j->budget_cut = 0;
    if (max <= 0)
        return;
    used = budget_used(j);
    for (i = 0; i < j->nslots; i++) {
        if (j->slots[i].state != SLOT_LOOKUP)
            continue;
        if (used < (size_t)max) {
            used++;
        } else {
            j->slots[i].state = SLOT_OVER;
            j->budget_cut = 1;
        }
    }
}

int sched_generation_open(const struct sched_job *j)
{
    size_t i;
    for (i = 0; i < j->nslots; i++)
        if (j->slots[i].state != SLOT_DONE && j->slots[i].state != SLOT_OVER)
            return 1;
    return 0;
}

int sched_budget_spent(const struct sched_job *j)
{
    size_t i;
    if (!j->budget_cut)
        return 0;
    for (i = 0; i < j->nslots; i++)
        if (j->slots[i].state == SLOT_LOOKUP || j->slots[i].state == SLOT_WAITING ||
            j->slots[i].state == SLOT_INFLIGHT)
            return 0;
    return 1;
}

/* A history clone of an evaluation the GA observed (sched_history.c) rather than one this job
 * was told: the GA now counts it as this job's result, so the job records it as a cached
 * evaluation of its own (trajectory row, best) without telling the GA again. A clone of an
 * evaluation already in the trajectory is left alone, but may still be the best: a job
 * resumed after the row was written takes the same best as one that ran through. The
 * reference keeps its own row (generation 0). Returns 0, or the store's code (j is paused). */
static int slot_adopt_observed(struct sched_job *j, size_t i)
{
    struct slot *sl = &j->slots[i];
    struct store_eval e;
    struct metric_score sc;
    char err[512];
    int recorded, rc;
    json_t *ev;

    if (!sl->params && sched_slot_resolve(j, sl, err, sizeof err) != 0)
        return 0; /* cannot be keyed: the GA's own result stands, with no row */
    if (j->dflt_resolved && !strcmp(sl->key, j->dflt.key))
        return 0;
    rc = store_eval_lookup(j->s->store, sl->key, &e, err, sizeof err);
    if (rc == STORE_ENOTFOUND)
        return 0; /* observed, then replaced or never stored under this key */
    if (rc != 0) {
        sched_job_pause(j, "cannot read an observed evaluation", err);
        return rc;
    }
    recorded = sched_seen(j, e.id);
    if (e.status == STORE_EVAL_OK)
        metric_score(&e.stats, &j->metric, &sc);
    if (!recorded) {
        /* A resumed job replays this row: without it the store would not hold what the GA
         * counted as this job's result. */
        rc = store_job_eval_add(j->s->store, j->id, j->seq, (int)j->slots_generation, e.id, 1,
                                e.status == STORE_EVAL_OK ? sc.total : NAN, err, sizeof err);
        if (rc != 0) {
            store_eval_clear(&e);
            sched_job_pause(j, "cannot record the job's trajectory", err);
            return rc;
        }
        j->seq++;
        sched_row_count(j, 1);
        sched_seen_add(j, e.id);
    }
    if (e.status == STORE_EVAL_OK && sc.total < j->best_score) {
        j->best_score = sc.total;
        j->best_eval = e.id;
        if (j->best_mesh) { /* a cached best: meshed again at the end */
            unlink(j->best_mesh);
            free(j->best_mesh);
            j->best_mesh = NULL;
        }
    }
    if (!recorded) {
        ev = json_pack("{s:I, s:I, s:i, s:O*, s:s, s:o, s:s, s:o}", "job", (json_int_t)j->id,
                       "seq", (json_int_t)++j->notes, "generation", (int)j->slots_generation,
                       "params", sl->params, "status",
                       e.status == STORE_EVAL_OK ? "ok" : "failed", "score",
                       e.status == STORE_EVAL_OK ? json_real(sc.total) : json_null(), "clone",
                       "store", "best_score",
                       isfinite(j->best_score) ? json_real(j->best_score) : json_null());
        sched_emit_progress(j, ev, e.status == STORE_EVAL_OK ? NULL : e.reason);
    }
    store_eval_clear(&e);
    return 0;
}

/* Copies the GA's current generation into slots. Returns 0, or a negative code with err (the
 * job then fails with it: sched_slots_fill). */
static int slots_load(struct sched_job *j, char *err, size_t errlen)
{
    const struct ga_candidate *c;
    struct ga_stats gs;
    size_t n, i;

    slots_clear(j);
    if (j->study)
        return study_slots_load(j, err, errlen);
    if (ga_ask(j->ga, &c, &n) != 0) {
        snprintf(err, errlen, "the GA has no generation to give (a breed is due)");
        return SCHED_EINVAL;
    }
    ga_stats(j->ga, &gs);
    j->slots_generation = gs.generation;
    if (n == 0)
        return 0;
    j->slots = calloc(n, sizeof(*j->slots));
    if (!j->slots) {
        snprintf(err, errlen, "out of memory for generation %u", j->slots_generation);
        return SCHED_ENOMEM;
    }
    j->nslots = n;
    for (i = 0; i < n; i++) {
        struct slot *sl = &j->slots[i];
        sl->values = malloc(j->nvars * sizeof(double));
        if (!sl->values) {
            snprintf(err, errlen, "out of memory for generation %u", j->slots_generation);
            return SCHED_ENOMEM;
        }
        memcpy(sl->values, c[i].values, j->nvars * sizeof(double));
        sl->seeded = c[i].seeded;
        sl->state = c[i].clone != GA_CLONE_NONE || c[i].told ? SLOT_DONE : SLOT_LOOKUP;
        sl->adopt = c[i].clone == GA_CLONE_HISTORY;
    }
    slots_apply_budget(j);
    return 0;
}

/* Records the history clones of the generation just loaded (slot_adopt_observed). Returns 0,
 * or the store's code when a trajectory row could not be written: the job is paused then,
 * and the rows not yet written are tried again when it resumes. */
static int slots_adopt(struct sched_job *j)
{
    size_t i;
    int rc;
    for (i = 0; i < j->nslots; i++)
        if (j->slots[i].adopt) {
            if ((rc = slot_adopt_observed(j, i)) != 0)
                return rc;
            j->slots[i].adopt = 0;
        }
    return 0;
}

/* The reference design: fixed values as given, every variable at the mesher's default. */
static json_t *default_params(const json_t *spec)
{
    json_t *given = json_deep_copy(json_object_get(spec, "fixed")), *v;
    size_t i;
    if (!json_is_object(given)) {
        json_decref(given);
        return NULL;
    }
    json_array_foreach(json_object_get(spec, "variables"), i, v) {
        json_t *d = json_object_get(v, "default");
        const char *name = json_string_value(json_object_get(v, "name"));
        if (name && d)
            json_object_set_new(given, name, json_is_boolean(d) ? json_integer(json_is_true(d))
                                                                : json_deep_copy(d));
    }
    return given;
}

/* Resolves `given` (stolen) into sl->params, as the worker will resolve it, and its key. A
 * slot without GA values is the reference design. */
int sched_slot_resolve(struct sched_job *j, struct slot *sl, char *err, size_t errlen)
{
    json_t *given = sl->values ? jobspec_params(j->spec, sl->values) : default_params(j->spec);
    json_t *keyed;
    int rc;

    if (!given) {
        snprintf(err, errlen, "the candidate's parameters could not be built");
        return SCHED_EINVAL;
    }
    rc = space_resolve(&j->ad->space, given, j->metric.size, &sl->params, err, errlen);
    json_decref(given);
    if (rc != 0)
        return SCHED_EINVAL;
    /* The oversize count depends on the edge limit, so it is part of what the stored raw
     * statistics mean: evaluations measured at another limit are not clones. */
    keyed = json_deep_copy(sl->params);
    if (j->metric.max_edge > 0)
        json_object_set_new(keyed, "@max_edge", json_real(j->metric.max_edge));
    /* Likewise the regional raw statistics (mesh/regions.h) depend on the region definitions
     * (which curves, which target layer count); the key takes numbers, so a fingerprint of
     * them. A job without regions keeps its old key. */
    if (j->metric.nregions)
        json_object_set_new(keyed, "@regions",
                            json_integer(metric_regions_fingerprint(&j->metric)));
    /* An area's mesh is that surface alone with its curves' node counts (sched_area.c). */
    if (json_object_get(j->spec, "area"))
        json_object_set_new(keyed, "@area", json_integer(jobspec_area_key(j->spec)));
    /* And a section measured through a sweep has that sweep's volume statistics. */
    if (j->metric.score_volume)
        json_object_set_new(keyed, "@sweep",
                            json_integer(sweep_spec_fingerprint(&j->metric.sweep)));
    rc = clone_key(j->hash, j->ad->name, j->ad->version, keyed, sl->key, err, errlen);
    json_decref(keyed);
    return rc == 0 ? 0 : SCHED_EINVAL;
}

int sched_own(const struct sched_job *j, int64_t eval_id)
{
    size_t i;
    for (i = 0; i < j->nown; i++)
        if (j->own[i] == eval_id)
            return 1;
    return 0;
}

int sched_own_found(struct sched_job *j, const struct store_eval *e)
{
    if (sched_own(j, e->id))
        return 1;
    /* One whose answer came while the daemon shut down was stored, not told, and has no row:
     * the resumed job asks for it again and finds its own mesh. (A deleted job's evaluations
     * have no first job, so a reused id never claims them.) */
    if (j->id <= 0 || e->first_job != j->id)
        return 0;
    sched_own_add(j, e->id);
    return 1;
}

int sched_seen(const struct sched_job *j, int64_t eval_id)
{
    size_t i;
    for (i = 0; i < j->nseen; i++)
        if (j->seen[i] == eval_id)
            return 1;
    return 0;
}

void sched_seen_add(struct sched_job *j, int64_t eval_id)
{
    if (eval_id < 0 || sched_seen(j, eval_id))
        return;
    /* Out of memory: at worst a replayed row is offered twice; the store keeps the first. */
    if (array_grow((void **)&j->seen, &j->capseen, j->nseen + 1, sizeof(*j->seen)) != 0)
        return;
    j->seen[j->nseen++] = eval_id;
}

/* The clone key a candidate with GA values `values` is looked up by. */
int sched_values_key(struct sched_job *j, const double *values, char key[65], char *err,
                     size_t errlen)
{
    struct slot tmp = {0};
    int rc;
    tmp.values = (double *)values; /* only read */
    rc = sched_slot_resolve(j, &tmp, err, errlen);
    json_decref(tmp.params);
    if (rc == 0)
        memcpy(key, tmp.key, 65);
    return rc;
}

void sched_row_count(struct sched_job *j, int clone)
{
    if (clone)
        j->cached++;
    else
        j->meshed++;
}

void sched_own_add(struct sched_job *j, int64_t eval_id)
{
    /* Out of memory: where it is found again it counts as cached, not as meshed. */
    if (array_grow((void **)&j->own, &j->capown, j->nown + 1, sizeof(*j->own)) != 0)
        return;
    j->own[j->nown++] = eval_id;
}

/* Tells slot i's result to the GA and records it. `stats` NULL means a failure with `reason`.
 * `meshed` says whether this job produced the mesh (else it came from the cache). */
void sched_slot_tell(struct sched_job *j, size_t i, int64_t eval_id,
                     const struct metric_stats *stats, const char *reason, int meshed,
                     int already_recorded, char *mesh_file, const char *mesh_sha256)
{
    struct slot *sl = &j->slots[i];
    struct metric_score sc;
    double score = NAN;
    char err[256];
    /* A study's point i is its trajectory row of "generation" i + 1 (studyspec_matrix). */
    unsigned gen = j->study ? (unsigned)i + 1 : j->slots_generation;
    json_t *ev;

    if (j->study && j->study->recorded[i])
        already_recorded = 1;

    if (stats) {
        metric_score(stats, &j->metric, &sc);
        score = sc.total;
    }
    /* The trajectory row first: a resumed job replays it, so the GA is told nothing the store
     * does not hold. If it cannot be written the job pauses and the slot is looked up again
     * later (the evaluation itself is committed). */
    if (!already_recorded && eval_id >= 0) {
        if (store_job_eval_add(j->s->store, j->id, j->seq, (int)gen, eval_id, !meshed,
                               stats ? score : NAN, err, sizeof err) != 0) {
            sched_job_pause(j, "cannot record the job's trajectory", err);
            sl->state = SLOT_LOOKUP;
            if (mesh_file) {
                unlink(mesh_file);
                free(mesh_file);
            }
            return;
        }
        j->seq++;
        sched_row_count(j, !meshed);
    }
    if (!stats && reason)
        snprintf(j->last_failure, sizeof j->last_failure, "%s", reason);
    sl->state = SLOT_DONE;
    sched_seen_add(j, eval_id);
    if (stats && score < j->best_score) {
        j->best_score = score;
        j->best_eval = eval_id;
        /* Keep the best mesh this run produced; a cached best is meshed again at the end. */
        if (j->best_mesh) {
            unlink(j->best_mesh);
            free(j->best_mesh);
            j->best_mesh = NULL;
        }
        j->best_mesh = mesh_file; /* owned now */
    } else if (mesh_file) {
        unlink(mesh_file);
        free(mesh_file);
    }

    ev = json_pack("{s:I, s:I, s:i, s:O*, s:s, s:o, s:o, s:o}", "job", (json_int_t)j->id, "seq",
                   (json_int_t)++j->notes, "generation", (int)gen, "params", sl->params,
                   "status", stats ? "ok" : "failed", "score",
                   stats ? json_real(score) : json_null(), "clone",
                   meshed ? json_null() : json_string("store"), "best_score",
                   isfinite(j->best_score) ? json_real(j->best_score) : json_null());
    /* Told as an evaluation whether it was meshed now or found in the store: max_iterations
     * then counts evaluations, so a job's course never depends on what the store happens to
     * hold (an identical resubmission takes the same path, meshing nothing) and the store
     * only makes it cheaper. */
    if (j->study) {
        j->study->told++;
        j->study->failures += !stats;
        j->study->recorded[i] = 1;
    } else if (ga_tell_mesh(j->ga, i, stats ? score : 0.0, !stats, 0,
                            stats ? mesh_sha256 : NULL, err, sizeof err) != 0) {
        fprintf(stderr, "meshtuned: job %" PRId64 ": tell failed: %s\n", j->id, err);
    }
    sched_emit_progress(j, ev, stats ? NULL : reason);
    /* The tell that completes a generation leaves the next to be bred off the loop, and the
     * checkpoint at that boundary to when it is bred (sched_breed.c). */
    if (!j->study && ga_breed_due(j->ga)) {
        slots_clear(j);
        sched_breed(j, 1);
    } else if (!sched_job_running(j)) {
        slots_clear(j);
        if (sched_checkpoint(j, err, sizeof err) != 0) {
            /* The GA in memory is right; the store's copy is a generation behind. Nothing
             * more runs until it is written (a crash now would replay one generation, which
             * the store answers). */
            j->checkpoint_pending = 1;
            sched_job_pause(j, "cannot checkpoint the job", err);
        }
    }
}

/* A stored evaluation whose statistics are of an older version lacks terms the metric now
 * scores: a miss, re-meshed, and the new row replaces it (store.c). */
static int stats_outdated(struct store_eval *e)
{
    return e->status == STORE_EVAL_OK && e->stats.version < METRIC_STATS_VERSION;
}

/* Looks slot sl up in the store: 0 with *e filled (the caller clears it) on a hit the job may
 * use. A stored failure whose reason shows an accident, not the parameters (rows written
 * before workers reported causes, eval_cause.h), is a miss: the slot is meshed again and its
 * result replaces that row. So is a success whose statistics are of an older version
 * (stats_outdated). */
int sched_slot_lookup(struct sched_job *j, struct slot *sl, struct store_eval *e)
{
    char err[512];
    /* A store that cannot be read now is a miss too: meshing again costs time, not results. */
    if (store_eval_lookup(j->s->store, sl->key, e, err, sizeof err) != 0)
        return SCHED_ENOTFOUND;
    if (e->status == STORE_EVAL_FAILED && eval_reason_environmental(e->reason)) {
        sl->replace = 1;
        store_eval_clear(e);
        return SCHED_ENOTFOUND;
    }
    if (stats_outdated(e)) {
        store_eval_clear(e);
        return SCHED_ENOTFOUND;
    }
    return 0;
}

/* A candidate of the current generation found in the store (job_lookups). */
struct lookup_hit {
    size_t slot;
    struct store_eval e;
    int mine;     /* this job meshed it (before a restart) */
    int recorded; /* its trajectory row is written already */
};

/* Writes the trajectory rows of the hits that have none, in one transaction, numbered from
 * j->seq on in slot order, as the tells one by one would number them. Returns 0, or the
 * store's code with err: then none is written. */
static int hits_record(struct sched_job *j, const struct lookup_hit *h, size_t n, char *err,
                       size_t errlen)
{
    struct store *st = j->s->store;
    int64_t seq = j->seq;
    int rc = store_tx_begin(st, err, errlen);
    if (rc != 0)
        return rc;
    for (size_t k = 0; rc == 0 && k < n; k++) {
        struct metric_score sc;
        unsigned gen = j->study ? (unsigned)h[k].slot + 1 : j->slots_generation;
        if (h[k].recorded)
            continue;
        if (h[k].e.status == STORE_EVAL_OK)
            metric_score(&h[k].e.stats, &j->metric, &sc);
        rc = store_job_eval_add(st, j->id, seq++, (int)gen, h[k].e.id, !h[k].mine,
                                h[k].e.status == STORE_EVAL_OK ? sc.total : NAN, err, errlen);
    }
    if (rc != 0) {
        store_tx_rollback(st);
        return rc;
    }
    return store_tx_commit(st, err, errlen); /* rolls back when it fails */
}

/* Looks every new candidate of the current generation up in the store and tells the hits in
 * slot order. Their trajectory rows are written first, all in one transaction (an identical
 * resubmission is nothing but hits: one commit a generation instead of one a candidate), so
 * the GA is still told nothing the store does not hold. */
static void job_lookups(struct sched_job *j)
{
    struct lookup_hit *hits = j->nslots ? calloc(j->nslots, sizeof(*hits)) : NULL;
    size_t i, n = 0, k;
    char err[512];
    int failed = -1; /* a slot that cannot be keyed: told as a failure after the hits */

    if (!hits && j->nslots) {
        /* Out of memory: the next advance looks again. */
        sched_job_pause(j, "cannot look up the generation", "out of memory");
        return;
    }
    for (i = 0; i < j->nslots && failed < 0; i++) {
        struct slot *sl = &j->slots[i];
        struct lookup_hit *h = &hits[n];
        if (sl->state != SLOT_LOOKUP)
            continue;
        if (!sl->params && sched_slot_resolve(j, sl, err, sizeof err) != 0) {
            failed = (int)i; /* a value the space refuses cannot be meshed: a failure */
            break;
        }
        if (sched_slot_lookup(j, sl, &h->e) != 0) {
            store_eval_clear(&h->e);
            sl->state = SLOT_WAITING;
            continue;
        }
        h->slot = i;
        h->mine = sched_own_found(j, &h->e);
        /* The seeded defaults are the reference: its trajectory row (generation 0) is theirs
         * too, so one mesh is one row. Not in a study: each grid point has a row of its own
         * (generation i + 1), also the point at the defaults (a categorical axis always holds
         * one). */
        h->recorded = j->study ? j->study->recorded[i]
                               : sched_seen(j, h->e.id) || h->e.id == j->default_eval;
        /* Nor twice in one generation, as the tell of the first would have made it seen. */
        for (k = 0; !j->study && k < n; k++)
            h->recorded |= hits[k].e.id == h->e.id;
        n++;
    }
    if (n && hits_record(j, hits, n, err, sizeof err) != 0) {
        /* Looked up again once the job resumes (the evaluations themselves are stored). */
        sched_job_pause(j, "cannot record the job's trajectory", err);
        failed = -1;
        k = 0;
        goto out;
    }
    for (k = 0; k < n; k++) {
        struct lookup_hit *h = &hits[k];
        if (!h->recorded) {
            j->seq++;
            sched_row_count(j, !h->mine);
        }
        if (h->e.status == STORE_EVAL_OK)
            sched_slot_tell(j, h->slot, h->e.id, &h->e.stats, NULL, h->mine, 1, NULL,
                            h->e.mesh_sha256[0] ? h->e.mesh_sha256 : NULL);
        else
            sched_slot_tell(j, h->slot, h->e.id, NULL, h->e.reason, h->mine, 1, NULL, NULL);
        store_eval_clear(&h->e);
        if (!j->nslots || j->breeding || j->paused || j->finished) {
            /* The tell completed the generation or ended the job: the slots are gone. (Only
             * the last untold slot's tell does: the GA stops between generations, the budget
             * once the slots within it are told.) Rows written for any left stay the job's,
             * counted as a resumed job counts them. */
            failed = -1;
            for (k++; k < n; k++) {
                if (!hits[k].recorded) {
                    j->seq++;
                    sched_row_count(j, !hits[k].mine);
                }
                sched_seen_add(j, hits[k].e.id);
                store_eval_clear(&hits[k].e);
            }
            break;
        }
    }
    k = n;
out:
    for (; k < n; k++)
        store_eval_clear(&hits[k].e);
    free(hits);
    if (failed >= 0)
        sched_slot_tell(j, (size_t)failed, -1, NULL, err, 1, 1, NULL, NULL);
}

/* Brings a job forward as far as it goes without a worker: loads generations, answers clones,
 * finishes it. Loops because a generation of cache hits completes at once. */
int sched_job_mark_running(struct sched_job *j)
{
    char err[256];
    if (j->started)
        return 0;
    if (store_job_set_state(j->s->store, j->id, "running", NULL, NULL, err, sizeof err) != 0) {
        sched_job_pause(j, "cannot mark the job running", err);
        return -1;
    }
    j->started = 1;
    return 0;
}

void sched_job_advance(struct sched_job *j)
{
    size_t guard = 0;
    if (j->area) {
        sched_area_advance(j); /* it meshes nothing itself */
        return;
    }
    while (!j->finished && guard++ < 100000) {
        size_t i, open = 0;
        int running;
        if (j->breeding)
            return; /* the thread owns its GA; sched_breed.c pumps once it is bred */
        if (j->paused)
            return; /* the retry timer resumes it (sched_fault.c) */
        running = sched_job_running(j);
        /* A job whose GA has nothing to ask (every candidate known from the history) still
         * measures its reference first: the result is never worse than the default mesh. */
        if (j->cancelled || j->fail_reason || (!running && j->dflt_done)) {
            if (j->inflight == 0 && !j->best_meshing)
                sched_job_finish(j);
            return;
        }
        if (jobspec_area_pending(j->spec))
            return; /* an area waits for its neighbours' curves (sched_area.c) */
        sched_history_observe(j); /* before the first ask; once */
        sched_default_prepare(j);
        if (!j->nslots && running) {
            char err[256], msg[320];
            if (!j->study && ga_breed_due(j->ga)) {
                /* Generation 1, or the next after a first generation of clones: bred off the
                 * loop too, not a generation boundary of tells (no checkpoint). */
                sched_breed(j, 0);
                continue;
            }
            if (slots_load(j, err, sizeof err) != 0) {
                /* Not the user's doing: the job fails and says why. */
                slots_clear(j);
                snprintf(msg, sizeof msg, "internal error: generation %u: %s",
                         j->slots_generation, err);
                sched_job_fail(j, "failed", msg);
                continue;
            }
            if (slots_adopt(j) != 0)
                return; /* paused */
            continue; /* GA done, or every slot beyond max_iterations: the top says */
        }
        if (j->nslots && slots_adopt(j) != 0)
            return; /* rows left over from a pause */
        if (sched_job_mark_running(j) != 0)
            return; /* paused */
        sched_default_lookup(j);
        if (!j->dflt_done)
            return; /* the reference first: the seeded defaults are then found, not meshed */
        job_lookups(j);
        if (!j->nslots)
            continue; /* a generation completed: load the next */
        for (i = 0; i < j->nslots; i++)
            open += j->slots[i].state == SLOT_LOOKUP;
        if (!sched_generation_open(j) && !j->study && !j->budget_cut) {
            /* Nothing of it is evaluated or told: a generation made only of clones (the GA's
             * first, every candidate observed). The next ask completes it (ga.h). */
            slots_clear(j);
            continue;
        }
        if (!open)
            return; /* waiting for workers */
    }
}
