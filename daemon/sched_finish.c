/* sched_finish.c: the end of a job (scheduler.h): its best mesh (meshed again when it came from
 * the cache), last checkpoint and final state are committed, and only then do watchers get
 * "job.done"; a write that fails pauses the job instead.
 */
#include "scheduler.h"

#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../ga/ga.h"
#include "../util/file.h"
#include "sched_int.h"

/* Meshes the best parameters again when the best came from the cache, so the job's result
 * always carries a mesh. Returns 1 if a re-mesh was dispatched. */
static int remesh_best(struct sched_job *j)
{
    double *x;
    struct slot tmp = {0};
    char err[256];
    int rc;
    if (j->best_mesh || j->best_eval < 0 || j->cancelled || j->best_remeshed || j->study)
        return 0; /* a study's result is its matrix, not a mesh */
    j->best_remeshed = 1;
    /* A mesh of it already stored (an identical resubmission's best): copied, not meshed. A
     * store that cannot say is a miss: meshing again costs time, not results. */
    if (store_job_reuse_best_mesh(j->s->store, j->id, j->best_eval, err, sizeof err) == 0)
        return 0;
    x = malloc(j->nvars * sizeof(double));
    if (!x || ga_best(j->ga, x, NULL) != 0) {
        free(x);
        return 0;
    }
    tmp.values = x;
    rc = sched_slot_resolve(j, &tmp, err, sizeof err);
    free(x);
    if (rc != 0)
        return 0;
    rc = sched_dispatch(j, SLOT_BEST, tmp.params, sched_mesh_path(j, "best"));
    json_decref(tmp.params);
    if (rc != 0)
        return 0;
    j->best_meshing = 1;
    return 1;
}

/* Writes the best mesh this run holds into the job's row. Returns 0 or the store's code with
 * err. A mesh file that cannot be read back is logged and left out (the result then has no
 * mesh). */
static int best_mesh_store(struct sched_job *j, char *err, size_t errlen)
{
    char *buf;
    size_t len;
    int rc;
    if (!j->best_mesh)
        return 0;
    if ((rc = file_read(j->best_mesh, STORE_VALUE_MAX, &buf, &len)) != 0) {
        fprintf(stderr, "meshtuned: job %" PRId64 ": cannot read its best mesh %s: %s\n",
                j->id, j->best_mesh, strerror(-rc));
        return 0;
    }
    rc = store_job_set_best_mesh(j->s->store, j->id, buf, len, err, errlen);
    free(buf);
    return rc;
}

/* Ends the job: its best mesh, last checkpoint and final state are committed first, and only
 * then do watchers get "job.done". A write that fails pauses the job instead, and the retry
 * timer comes back here once writes work again (remesh_best is not repeated). */
void sched_job_finish(struct sched_job *j)
{
    const char *state = j->cancelled     ? "cancelled"
                        : j->fail_reason ? "failed"
                        : j->best_eval >= 0 ? "done"
                                            : "failed";
    const char *why = j->cancelled     ? "cancelled"
                      : j->fail_reason ? j->fail_cause
                      : j->study       ? "grid_complete"
                      : ga_done(j->ga) != GA_RUNNING ? ga_stop_name(ga_done(j->ga))
                                                     : "max_iterations"; /* the daemon's cut */
    /* A job where nothing could be meshed says why. */
    char err[256], why_failed[1100], last[1024];
    const char *error = NULL;
    json_t *ev;

    if (!j->cancelled && !j->fail_reason && remesh_best(j))
        return; /* finished when the mesh arrives */
    if (best_mesh_store(j, err, sizeof err) != 0) {
        sched_job_pause(j, "cannot store the best mesh", err);
        return;
    }
    if (sched_checkpoint(j, err, sizeof err) != 0) {
        sched_job_pause(j, "cannot checkpoint the job", err);
        return;
    }
    if (!strcmp(state, "failed")) {
        /* The last reason as the user knows the geometry: an older worker's load error names
         * the daemon's copy of it. */
        sched_job_user_text(j, j->last_failure, last, sizeof last);
        snprintf(why_failed, sizeof why_failed, "every evaluation failed%s%s",
                 last[0] ? "; the last: " : "", last);
        error = j->fail_reason ? j->fail_reason : why_failed;
    }
    if (store_job_set_state(j->s->store, j->id, state, why, error, err, sizeof err) != 0) {
        sched_job_pause(j, "cannot record the job's end", err);
        return;
    }
    j->finished = 1;
    if (j->parent)
        j->s->repump = 1; /* its area job may assemble now */
    ev = json_pack("{s:I, s:s, s:s, s:o, s:o}", "job", (json_int_t)j->id, "state", state,
                   "stop_reason", why, "best_score",
                   isfinite(j->best_score) ? json_real(j->best_score) : json_null(),
                   "default_score",
                   isfinite(j->default_score) ? json_real(j->default_score) : json_null());
    if (ev && error)
        json_object_set_new(ev, "error", json_string(error));
    sched_emit(j, "job.done", ev);
    sched_watch_free_all(j);
}
