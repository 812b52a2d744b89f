/* sched_progress.c: what the scheduler tells about its jobs (scheduler.h): the events sent to
 * watchers (job.progress, job.done), and the live progress and statistics job.get and
 * server.stats read. */
#include "scheduler.h"

#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../ga/ga.h"
#include "sched_int.h"

/* ---- events ---- */

void sched_emit(struct sched_job *j, const char *method, json_t *event)
{
    struct sched_watch *w;
    for (w = j->watchers; w; w = w->next)
        w->cb(method, event, w->data);
    if (j->parent)
        sched_area_forward(j, method, event);
    json_decref(event);
}

void sched_emit_progress(struct sched_job *j, json_t *event, const char *reason)
{
    struct ga_stats gs;
    json_t *max_iterations;
    if (!event)
        return;
    sched_job_stats(j, &gs);
    max_iterations = json_object_get(json_object_get(j->spec, "ga"), "max_iterations");
    if (json_object_set_new(event, "reason", reason ? json_string(reason) : json_null()) < 0 ||
        json_object_set_new(event, "evaluations", json_integer((json_int_t)j->seq)) < 0 ||
        json_object_set_new(event, "meshes", json_integer((json_int_t)j->meshed)) < 0 ||
        json_object_set_new(event, "cached", json_integer((json_int_t)j->cached)) < 0 ||
        json_object_set_new(event, "clones", json_integer((json_int_t)gs.clones)) < 0 ||
        json_object_set_new(event, "failures", json_integer((json_int_t)gs.failures)) < 0 ||
        json_object_set_new(event, "max_iterations",
                            max_iterations ? json_copy(max_iterations) : json_null()) < 0 ||
        json_object_set_new(event, "elapsed_s",
                            json_real((double)(sched_now_ms(j->s) - j->started_ms) / 1000.0)) <
            0) {
        /* Out of memory: a watcher misses this note, the job goes on. */
        fprintf(stderr, "meshtuned: job %" PRId64 ": progress note out of memory\n", j->id);
        json_decref(event);
        return;
    }
    sched_emit(j, "job.progress", event);
}

int sched_watch(struct sched *s, int64_t id, sched_event_cb *cb, void *data,
                struct sched_watch **out)
{
    struct sched_job *j;
    for (j = s->jobs; j; j = j->next)
        if (j->id == id && !j->finished) {
            struct sched_watch *w = calloc(1, sizeof(*w));
            if (!w)
                return SCHED_ENOMEM;
            w->job = j;
            w->cb = cb;
            w->data = data;
            w->next = j->watchers;
            j->watchers = w;
            *out = w;
            return 0;
        }
    return SCHED_ENOTFOUND;
}

void sched_unwatch(struct sched *s, struct sched_watch *w)
{
    struct sched_watch **p;
    (void)s;
    for (p = &w->job->watchers; *p; p = &(*p)->next)
        if (*p == w) {
            *p = w->next;
            free(w);
            return;
        }
}

/* The candidate source's counters: the GA's, or a study's (every point is one evaluation).
 * While the GA is bred on the thread pool, the counters it had as the breed began: job.get
 * then shows the generation just completed, whole, until the next one is there. */
void sched_job_stats(const struct sched_job *j, struct ga_stats *gs)
{
    if (j->breeding) {
        *gs = j->breed_stats;
        return;
    }
    if (!j->study) {
        ga_stats(j->ga, gs);
        return;
    }
    memset(gs, 0, sizeof(*gs));
    gs->generation = j->study->told < j->study->n ? 0 : 1;
    gs->meshes = j->study->told;
    gs->failures = j->study->failures;
}

/* Whether the candidate source has more to give: a GA stops on its own rules between
 * generations, and the daemon stops it within one when max_iterations is reached. */
int sched_job_running(const struct sched_job *j)
{
    if (j->breeding)
        return 1; /* whether the GA stops there is decided by the breed */
    if (j->study)
        return j->study->told < j->study->n;
    return ga_done(j->ga) == GA_RUNNING && !sched_budget_spent(j);
}

static json_t *progress_json(const struct sched_job *j)
{
    struct ga_stats gs;
    const char *state = j->finished ? "done"
                        : j->paused ? "paused"
                        : j->started ? "running"
                                     : "queued";
    json_t *o;
    sched_job_stats(j, &gs);
    /* "evaluations" counts trajectory rows, as the store's job row does; "seq" is how many
     * job.progress notifications the job has sent (job.watch's answer). */
    o = json_pack("{s:I, s:s, s:s, s:i, s:I, s:I, s:I, s:I, s:I, s:I, s:o, s:o, s:f, s:I}",
                     "job", (json_int_t)j->id, "state", state, "project", j->project,
                     "generation", (int)gs.generation, "evaluations", (json_int_t)j->seq,
                     "meshes", (json_int_t)j->meshed, "cached", (json_int_t)j->cached,
                     "clones", (json_int_t)gs.clones, "failures",
                     (json_int_t)gs.failures, "max_iterations",
                     json_integer_value(json_object_get(json_object_get(j->spec, "ga"),
                                                        "max_iterations")),
                     "best_score", isfinite(j->best_score) ? json_real(j->best_score) : json_null(),
                     "default_score",
                     isfinite(j->default_score) ? json_real(j->default_score) : json_null(),
                     "elapsed_s", (double)(sched_now_ms(j->s) - j->started_ms) / 1000.0, "inflight",
                     (json_int_t)j->inflight);
    if (o && j->study)
        json_object_set_new(o, "study_points", json_integer((json_int_t)j->study->n));
    if (o)
        json_object_set_new(o, "observed", json_integer((json_int_t)j->observed));
    if (o)
        json_object_set_new(o, "seq", json_integer((json_int_t)j->notes));
    if (o)
        json_object_set(o, "max_generations",
                        json_object_get(json_object_get(j->spec, "ga"), "max_generations"));
    if (o && j->paused)
        json_object_set_new(o, "paused_reason", json_string(j->paused_reason));
    if (o && j->area)
        sched_area_progress(j, o);
    return o;
}

json_t *sched_job_progress(const struct sched *s, int64_t id)
{
    const struct sched_job *j;
    for (j = s->jobs; j; j = j->next)
        if (j->id == id && !j->finished)
            return progress_json(j);
    return NULL;
}

/* progress_json's state string, as a number for sched_live. */
static int64_t progress_state(const struct sched_job *j)
{
    return j->finished ? 3 : j->paused ? 2 : j->started ? 1 : 0;
}

int sched_job_live(const struct sched *s, int64_t id, struct sched_live *v)
{
    const struct sched_job *j;
    struct ga_stats gs;
    for (j = s->jobs; j; j = j->next)
        if (j->id == id && !j->finished)
            break;
    if (!j)
        return 0;
    if (j->paused || j->area)
        return SCHED_EINVAL;
    sched_job_stats(j, &gs);
    memset(v, 0, sizeof(*v)); /* `same` is compared as bytes */
    /* Every field of progress_json's object but the constants of the job (its id, project,
     * spec limits, study size) and the clock, in the same values. */
    v->same.state = progress_state(j);
    v->same.generation = (int)gs.generation;
    v->same.evaluations = j->seq;
    v->same.meshes = (int64_t)j->meshed;
    v->same.cached = (int64_t)j->cached;
    v->same.clones = (int64_t)gs.clones;
    v->same.failures = (int64_t)gs.failures;
    v->same.observed = (int64_t)j->observed;
    v->same.notes = j->notes;
    v->same.best_score = j->best_score;
    v->same.default_score = j->default_score;
    v->elapsed_s = (double)(sched_now_ms(j->s) - j->started_ms) / 1000.0;
    v->inflight = (int64_t)j->inflight;
    return 1;
}

json_t *sched_stats(const struct sched *s)
{
    const struct sched_job *j;
    size_t queued = 0, running = 0;
    for (j = s->jobs; j; j = j->next) {
        if (j->finished)
            continue;
        if (j->started)
            running++;
        else
            queued++;
    }
    return json_pack("{s:I, s:I, s:I}", "queued", (json_int_t)queued, "running",
                     (json_int_t)running, "inflight", (json_int_t)s->inflight);
}
