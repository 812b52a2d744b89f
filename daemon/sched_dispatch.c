/* sched_dispatch.c: the pool side of the scheduler (scheduler.h): fair dispatch of waiting
 * evaluations to free workers (round robin within the highest priority), and what comes back:
 * stored when it is a fact about the parameters, then told, retried, or failing the job
 * (eval_cause.h). Not here: what a generation is (sched_eval.c).
 */
#include "scheduler.h"

#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../mesh/metric.h"
#include "../mesh/metric_json.h"
#include "../proto/jobspec_area.h"
#include "../util/sha256.h"
#include "eval_cause.h"
#include "sched_int.h"

static void on_result(const struct pool_result *r, void *data);

static int job_has_waiting(const struct sched_job *j, size_t *slot)
{
    size_t i;
    if (j->finished || j->cancelled || j->fail_reason || j->paused)
        return 0;
    if (!j->dflt_done) {
        /* The reference goes first: its time sets every other evaluation's timeout. */
        if (j->dflt.state == SLOT_WAITING) {
            *slot = SLOT_DEFAULT;
            return 1;
        }
        return 0;
    }
    for (i = 0; i < j->nslots; i++)
        if (j->slots[i].state == SLOT_WAITING) {
            *slot = i;
            return 1;
        }
    return 0;
}

/* Whether the worker may leave slot's mesh unwritten unless it scores below *below: a GA
 * candidate's mesh is kept only as a new best (sched_slot_tell: strictly below j->best_score),
 * and best_score only falls, so a mesh scoring at or above the best when it was sent is never
 * read. Most are not, and writing them was the largest piece of an evaluation beyond the
 * mesher. Always written: the reference (kept for `meshtune compare`), the final re-mesh of a
 * cached best, and every candidate while there is no best yet. Any other evaluation's mesh a
 * user asks for is meshed again then (methods_mesh.c: same request, same mesh), and a best
 * whose mesh did not come (a worker whose score disagreed) is meshed again at the job's end
 * like a cached best (sched_finish.c). A worker that ignores if_below writes every mesh, as
 * before. */
static int write_below_of(const struct sched_job *j, size_t slot, double *below)
{
    if (slot == SLOT_DEFAULT || slot == SLOT_BEST || !isfinite(j->best_score))
        return 0;
    *below = j->best_score;
    return 1;
}

int sched_dispatch(struct sched_job *j, size_t slot, json_t *params, char *out_path)
{
    struct eval_ctx *ctx = calloc(1, sizeof(*ctx));
    json_t *req;
    double below;
    if (!ctx) {
        free(out_path);
        return SCHED_ENOMEM;
    }
    ctx->job = j;
    ctx->slot = slot;
    ctx->out_path = out_path;
    /* The job's whole metric (the regional metrics' definitions included, which the worker
     * measures with the mesh): the worker's score is then the job's, which write_below needs. */
    req = json_pack("{s:s, s:{s:s, s:s}, s:O, s:o, s:{s:s, s:b}}", "op", "mesh", "geometry",
                    "path", j->geometry_path, "sha256", j->hash, "params", params, "metric",
                    metric_settings_to_json(&j->metric), "output", "path", out_path, "binary", 0);
    if (req && j->timeout_ms)
        json_object_set_new(req, "timeout_ms", json_integer(j->timeout_ms));
    if (req && write_below_of(j, slot, &below))
        json_object_set_new(json_object_get(req, "output"), "if_below", json_real(below));
    /* An area of an area job: the worker meshes that surface alone (sched_area.c). */
    if (req && json_object_get(j->spec, "area"))
        json_object_set_new(req, "area", jobspec_area_request(j->spec));
    /* A sweep that scores the volume: the worker measures the section through it. */
    if (req && j->metric.score_volume)
        json_object_set(req, "sweep", json_object_get(j->spec, "sweep"));
    if (!req || pool_submit(j->s->pool, j->ad->name, req, on_result, ctx) != 0) {
        free(ctx->out_path);
        free(ctx);
        return SCHED_ENOMEM;
    }
    j->inflight++;
    j->ad->inflight++;
    j->s->inflight++;
    return 0;
}

char *sched_mesh_path(const struct sched_job *j, const char *what)
{
    char buf[4096];
    snprintf(buf, sizeof buf, "%s/meshes/job%" PRId64 "-%s.msh", j->s->state_dir, j->id, what);
    return sched_strdup(buf);
}

/* Evaluations in flight per worker of an adapter: one runs, and one more waits in the worker's
 * input behind it, which the worker reads the moment it has answered (daemon/pool_worker.c),
 * before the daemon has even read the answer: what the daemon does between two evaluations
 * (read, store, tell, send) is then beside the mesher, not between its meshes. (So a job of
 * higher priority submitted now waits for at most one queued evaluation per worker.) */
#define SCHED_AHEAD 2

/* Round robin among the jobs of the highest priority that have a candidate waiting and room
 * in flight on their adapter's workers: the one dispatched least recently goes next. */
static struct sched_job *pick(struct sched *s, size_t *slot)
{
    struct sched_job *j, *best = NULL;
    size_t sl, best_slot = 0;
    for (j = s->jobs; j; j = j->next) {
        if (j->ad->inflight >= SCHED_AHEAD * j->ad->workers || !job_has_waiting(j, &sl))
            continue;
        if (!best || j->priority > best->priority ||
            (j->priority == best->priority && j->last_pick < best->last_pick)) {
            best = j;
            best_slot = sl;
        }
    }
    *slot = best_slot;
    return best;
}

void sched_pump(struct sched *s)
{
    struct sched_job *j, **pp;
    if (s->pumping) {
        s->repump = 1;
        return;
    }
    s->pumping = 1;
    do {
        size_t slot;
        s->repump = 0;
        if (s->closing)
            break;
        for (j = s->jobs; j; j = j->next)
            sched_job_advance(j);
        while ((j = pick(s, &slot))) {
            struct slot *sl = slot == SLOT_DEFAULT ? &j->dflt : &j->slots[slot];
            char name[32];
            j->last_pick = ++s->clock;
            sl->state = SLOT_INFLIGHT;
            if (slot == SLOT_DEFAULT)
                snprintf(name, sizeof name, "default");
            else
                snprintf(name, sizeof name, "s%u-%zu", j->slots_generation, slot);
            if (sched_dispatch(j, slot, sl->params, sched_mesh_path(j, name)) != 0) {
                sl->state = SLOT_WAITING;
                break; /* out of memory or the pool refuses: try again on the next pump */
            }
        }
    } while (s->repump);
    s->pumping = 0;
    /* The checkpoints of generations bred since (sched_breed.c), now that their first
     * candidates are with the workers. A job bred again meanwhile (a generation all found in
     * the store) is checkpointed when that breed returns; a finished one was by its end; a
     * paused one writes it before it resumes. */
    for (j = s->jobs; j; j = j->next) {
        char err[256];
        if (!j->checkpoint_due || j->breeding)
            continue;
        j->checkpoint_due = 0;
        if (j->finished)
            continue;
        if (j->paused || sched_checkpoint(j, err, sizeof err) != 0) {
            j->checkpoint_pending = 1;
            if (!j->paused)
                sched_job_pause(j, "cannot checkpoint the job", err);
        }
    }
    /* Finished jobs leave once nothing of theirs is in flight. */
    for (pp = &s->jobs; *pp;) {
        j = *pp;
        if (j->finished && j->inflight == 0) {
            *pp = j->next;
            sched_job_free(j);
        } else {
            pp = &j->next;
        }
    }
}

static const char *answer_mesh_sha256(const json_t *response);

/* Commits the result of slot sl, which the cause says is a fact about its parameters. Also for
 * a cancelled job or during shutdown: it is good history, and a restarted job finds it instead
 * of meshing again. Returns 0 with *id, or the store's code with err. */
static int result_store(struct sched_job *j, struct slot *sl, const struct pool_result *r,
                        const struct metric_stats *st, const char *reason, int64_t *id,
                        char *err, size_t errlen)
{
    struct store_eval_new e = {0};
    int ok = st != NULL;
    e.clone_key = sl->key;
    e.geometry_hash = j->hash;
    e.adapter = j->ad->name;
    e.mesher_version = j->ad->version;
    e.params = sl->params;
    e.status = ok ? STORE_EVAL_OK : STORE_EVAL_FAILED;
    e.reason = ok ? NULL : (reason ? reason : "failed");
    e.stats = st;
    /* Unknown (NAN, stored as NULL) when the worker measured nothing, e.g. after a timeout: 0
     * would read as "free". */
    e.mesh_ms = json_is_number(json_object_get(r->response, "mesh_ms"))
                    ? json_number_value(json_object_get(r->response, "mesh_ms"))
                    : NAN;
    e.score_ms = json_is_number(json_object_get(r->response, "score_ms"))
                     ? json_number_value(json_object_get(r->response, "score_ms"))
                     : NAN;
    e.first_job = j->id;
    e.replace_failure = sl->replace;
    e.mesh_sha256 = ok ? answer_mesh_sha256(r->response) : NULL;
    return store_eval_put(j->s->store, &e, id, err, errlen);
}

/* The re-mesh of a best that came from the cache (SLOT_BEST) came back. */
static void best_result(struct sched_job *j, const struct pool_result *r, struct eval_ctx *ctx)
{
    j->best_meshing = 0;
    if (r->status == POOL_OK) {
        free(j->best_mesh);
        j->best_mesh = ctx->out_path;
        ctx->out_path = NULL;
    } else if (eval_reason_disk_full(r->reason)) {
        /* Worth another try once there is room: the result should carry its mesh. */
        j->best_remeshed = 0;
        sched_job_pause(j, "the best mesh could not be written", r->reason);
    }
}

/* The reference (the job's first evaluation, meshed alone) got no answer because its worker
 * stopped answering (eval_reason_worker_hang): the geometry hangs while loading. Retrying
 * would cost the whole worker timeout every time. */
static int reference_hang(const struct eval_ctx *ctx, const struct pool_result *r)
{
    return ctx->slot == SLOT_DEFAULT && r->status == POOL_FAILED && !r->response &&
           eval_reason_worker_hang(r->reason);
}

/* The mesh's identity in a worker's answer (adapters/PROTOCOL.md), borrowed; NULL from a
 * worker that does not send one (the exec adapter's external mesher, an older worker). */
static const char *answer_mesh_sha256(const json_t *response)
{
    const char *sha = json_string_value(json_object_get(response, "mesh_sha256"));
    return sha256_is_hex(sha) ? sha : NULL;
}

static void on_result(const struct pool_result *r, void *data)
{
    struct eval_ctx *ctx = data;
    struct sched_job *j = ctx->job;
    struct sched *s = j->s;
    char err[512];

    j->inflight--;
    j->ad->inflight--;
    s->inflight--;

    if (ctx->slot == SLOT_BEST) {
        best_result(j, r, ctx);
    } else {
        struct slot *sl = ctx->slot == SLOT_DEFAULT ? &j->dflt
                          : ctx->slot < j->nslots   ? &j->slots[ctx->slot]
                                                    : NULL;
        struct metric_stats st;
        int64_t id = -1;
        const char *reason = r->reason;
        int ok = r->status == POOL_OK, stale = !sl || sl->state != SLOT_INFLIGHT;
        int store_failed = 0;
        enum eval_cause cause;

        if (ok && metric_stats_from_json(json_object_get(r->response, "stats"), &st, err,
                                         sizeof err) != 0) {
            ok = 0;
            reason = err;
        }
        if (ok && json_is_false(json_object_get(r->response, "mesh_written"))) {
            free(ctx->out_path); /* scored at or above the best: no file (write_below_of) */
            ctx->out_path = NULL;
        }
        if (!reason)
            reason = "failed";
        cause = ok ? EVAL_CAUSE_PARAMETERS : eval_cause_of(r->response, reason);
        /* A failure while shutting down or after a cancel is the interruption's, whatever the
         * worker could tell (its child may have died of the process group's SIGTERM). */
        if (!ok && (s->closing || j->cancelled))
            cause = EVAL_CAUSE_ENVIRONMENT;
        else if (!ok && reference_hang(ctx, r))
            cause = EVAL_CAUSE_GEOMETRY;
        if (sl && cause == EVAL_CAUSE_PARAMETERS) {
            char serr[512];
            if (result_store(j, sl, r, ok ? &st : NULL, reason, &id, serr, sizeof serr) != 0) {
                fprintf(stderr, "meshtuned: job %" PRId64 ": cannot store evaluation: %s\n",
                        j->id, serr);
                snprintf(err, sizeof err, "%s", serr);
                store_failed = 1;
            } else if (!stale) {
                sched_own_add(j, id);
            }
        }
        if (s->closing || j->finished || j->cancelled || j->fail_reason || stale) {
            /* Shutting down, cancelled or failing: nothing is told, and a cancelled job
             * records nothing more (its result above is history for later jobs); a restart
             * asks again and finds what was committed. */
        } else if (store_failed) {
            /* Meshed again once the job resumes. */
            sl->state = SLOT_WAITING;
            sched_job_pause(j, "cannot store an evaluation", err);
        } else if (cause == EVAL_CAUSE_GEOMETRY) {
            sl->state = SLOT_DONE;
            /* The hash stands for the geometry: sched_job_fail_geometry names it as the user
             * named it. */
            char hang[800];
            if (reference_hang(ctx, r))
                snprintf(hang, sizeof hang, "%s: the worker stopped answering (%s) while "
                         "loading it for the job's first evaluation", j->hash, reason);
            sched_job_fail_geometry(j, reference_hang(ctx, r) ? hang : reason);
        } else if (cause == EVAL_CAUSE_ENVIRONMENT) {
            sched_slot_retry(j, sl, reason);
        } else if (ctx->slot == SLOT_DEFAULT) {
            sched_default_record(j, id, ok ? &st : NULL,
                                 json_number_value(json_object_get(r->response, "mesh_ms")),
                                 ok ? NULL : reason, ok ? ctx->out_path : NULL);
            if (ok)
                ctx->out_path = NULL; /* default_record kept or removed it */
        } else {
            sched_slot_tell(j, ctx->slot, id, ok ? &st : NULL, ok ? NULL : reason, 1, 0,
                            ok ? ctx->out_path : NULL,
                            ok ? answer_mesh_sha256(r->response) : NULL);
            if (ok)
                ctx->out_path = NULL; /* slot_tell kept or removed it */
        }
    }
    if (ctx->out_path) {
        unlink(ctx->out_path);
        free(ctx->out_path);
    }
    free(ctx);
    if (s->closing) {
        if (s->inflight == 0)
            sched_fault_close(s);
        return;
    }
    sched_pump(s);
}
