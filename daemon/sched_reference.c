/* sched_reference.c: the job's reference evaluation (scheduler.h): every variable at the
 * mesher's own default, i.e. the mesh the engineer gets without meshtune. It is measured
 * first, sets the job's evaluation timeout, competes for best and is generation 0 of the
 * trajectory. Not here: the GA's candidates (sched_eval.c).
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
#include "../proto/jobspec.h"
#include "../util/file.h"
#include "sched_int.h"

/* The evaluation timeout of a job: generous against its reference mesh (a candidate 50 times
 * slower than the defaults is not a mesh anyone wants) but never above the workers' own, and
 * at least 2 s so that noise on a loaded machine does not fail good candidates. Without it a
 * pathological parameter set (Gmsh 4.8.4 spends minutes on some curvature settings) costs the
 * whole worker timeout every time the GA proposes something like it. */
static void set_timeout(struct sched_job *j, double reference_ms)
{
    double t = 50.0 * reference_ms;
    if (t < 2000)
        t = 2000;
    if (j->ad->timeout_ms && t > j->ad->timeout_ms)
        t = j->ad->timeout_ms;
    j->timeout_ms = (unsigned)t;
}

/* The reference evaluation in the job's row and, as generation 0, in its trajectory (so the
 * result and the plots can show it). Returns 0 or the store's code with err. */
static int default_store(struct sched_job *j, int64_t eval_id, double score, char *err,
                         size_t errlen)
{
    int rc;
    if (eval_id <= 0)
        return 0;
    rc = store_job_set_default_eval(j->s->store, j->id, eval_id, score, err, errlen);
    if (rc == 0 && !sched_seen(j, eval_id)) {
        rc = store_job_eval_add(j->s->store, j->id, j->seq, 0, eval_id, !sched_own(j, eval_id),
                                score, err, errlen);
        if (rc == 0) {
            j->seq++;
            sched_row_count(j, !sched_own(j, eval_id));
        }
    }
    return rc;
}

void sched_default_record(struct sched_job *j, int64_t eval_id,
                          const struct metric_stats *stats, double mesh_ms, const char *reason,
                          char *mesh_file)
{
    struct metric_score sc;
    double score = NAN;
    char err[256];
    json_t *ev;
    if (stats) {
        metric_score(stats, &j->metric, &sc);
        score = sc.total;
    }
    if (default_store(j, eval_id, score, err, sizeof err) != 0) {
        /* Looked up again once the job resumes: the evaluation itself is committed. */
        sched_job_pause(j, "cannot record the reference evaluation", err);
        j->dflt.state = SLOT_LOOKUP;
        if (mesh_file) {
            unlink(mesh_file);
            free(mesh_file);
        }
        return;
    }
    j->dflt_done = 1;
    j->dflt.state = SLOT_DONE;
    j->default_score = score;
    if (!stats && reason)
        snprintf(j->last_failure, sizeof j->last_failure, "%s", reason);
    j->default_eval = eval_id;
    /* Its trajectory row (default_store) counts like a candidate's: meshed by this job or
     * found in the store (proto/PROTOCOL.md, job.get). The GA's seeded defaults, when they
     * are this design, are told from it and write no row of their own (sched_slot_tell). */
    if (eval_id > 0)
        sched_seen_add(j, eval_id);
    /* pictures: keep the reference mesh for `meshtune compare` (best effort: a job without
     * it still runs, and compare says the default mesh is missing; nothing resumes from it). */
    if (stats && mesh_file && eval_id > 0) {
        char *buf;
        size_t len;
        if (file_read(mesh_file, STORE_VALUE_MAX, &buf, &len) == 0) {
            if (store_job_set_default_mesh(j->s->store, j->id, buf, len, err, sizeof err) != 0)
                fprintf(stderr, "meshtuned: job %" PRId64 ": default mesh not kept: %s\n",
                        j->id, err);
            free(buf);
        }
    }
    set_timeout(j, stats && isfinite(mesh_ms) ? mesh_ms : 0);
    /* The result is never worse than the mesh without meshtune: the reference competes for
     * best like any candidate (the GA's own seed is the nearest design inside the variables'
     * ranges, which need not be the mesher's default). */
    if (stats && j->default_score < j->best_score) {
        j->best_score = j->default_score;
        j->best_eval = eval_id;
        if (j->best_mesh) {
            unlink(j->best_mesh);
            free(j->best_mesh);
        }
        j->best_mesh = mesh_file;
        mesh_file = NULL;
    }
    if (mesh_file) {
        unlink(mesh_file);
        free(mesh_file);
    }
    ev = json_pack("{s:I, s:I, s:i, s:b, s:O*, s:s, s:o, s:o, s:o}", "job", (json_int_t)j->id,
                   "seq", (json_int_t)++j->notes, "generation", 0, "default", 1, "params",
                   j->dflt.params, "status", stats ? "ok" : "failed", "score",
                   stats ? json_real(j->default_score) : json_null(), "clone",
                   sched_own(j, eval_id) ? json_null() : json_string("store"), "best_score",
                   isfinite(j->best_score) ? json_real(j->best_score) : json_null());
    sched_emit_progress(j, ev, stats ? NULL : reason);
}

/* Resolves the reference design once, before the first generation is loaded, and finds out
 * whether it is the GA's seeded defaults: then the seed's tell is the reference's result (one
 * mesh, not two) and the reference is not counted apart against max_iterations. They differ
 * when a variable is narrowed so that its default lies outside (the seed is clamped) or is
 * relative to the target size (the seed starts from the size, the reference from the
 * mesher's own default). */
void sched_default_prepare(struct sched_job *j)
{
    double x[JOBSPEC_MAX_VARIABLES];
    struct slot seed = {0};
    char err[512];

    if (j->dflt_resolved)
        return;
    j->dflt_resolved = 1;
    if (sched_slot_resolve(j, &j->dflt, err, sizeof err) != 0) {
        sched_default_record(j, -1, NULL, NAN, err, NULL);
        return;
    }
    j->ref_counted = 1;
    if (j->study || jobspec_default_values(j->spec, x) < 0)
        return; /* no seeded defaults (job_build seeds exactly these) */
    seed.values = x;
    if (sched_slot_resolve(j, &seed, err, sizeof err) == 0 && !strcmp(seed.key, j->dflt.key))
        j->ref_counted = 0;
    json_decref(seed.params);
}

/* Looks the reference design up; on a miss it waits for a worker like any candidate. */
void sched_default_lookup(struct sched_job *j)
{
    struct store_eval e;
    char err[512];
    if (j->dflt_done || j->dflt.state != SLOT_LOOKUP)
        return;
    if (!j->dflt.params && sched_slot_resolve(j, &j->dflt, err, sizeof err) != 0) {
        sched_default_record(j, -1, NULL, NAN, err, NULL);
        return;
    }
    if (sched_slot_lookup(j, &j->dflt, &e) == 0) {
        (void)sched_own_found(j, &e); /* default_store counts its row by it */
        sched_default_record(j, e.id, e.status == STORE_EVAL_OK ? &e.stats : NULL,
                             e.mesh_ms, e.reason, NULL);
        store_eval_clear(&e);
        return;
    }
    store_eval_clear(&e);
    j->dflt.state = SLOT_WAITING;
}
