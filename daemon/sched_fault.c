/* sched_fault.c: the scheduler when something other than the parameters fails (scheduler.h).
 *
 * Only facts about the parameters are cached (eval_cause.h). The rest is handled here:
 * - a geometry that cannot be loaded fails its job at once, the message naming the user's file;
 * - an accident (no answer, a signal from outside, a shutdown, a fork that failed) is retried
 *   after a backoff that doubles, a bounded number of times, and then fails the job with it;
 * - a failed write (a full disk: the store, or a mesh file in the state directory) pauses the
 *   job: nothing of it is dispatched or told, so nothing the GA saw is missing from the store
 *   and a restart resumes exactly; every pause_retry_ms the job probes the state directory and
 *   the database and resumes by itself once both take writes again.
 * One libuv timer serves both waits. Not here: what is cached (sched_eval.c) and why a result
 * failed (the worker's business).
 */
#include "scheduler.h"

#include <errno.h>
#include <fcntl.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../util/io.h"
#include "../util/utf8.h"
#include "eval_cause.h"
#include "sched_int.h"

/* What the space probe writes: about a mesh file of a small job. A directory that cannot take
 * this much has no room for the next mesh either. */
#define SPACE_PROBE_BYTES (256u << 10)

static unsigned retry_base_ms(const struct sched *s)
{
    return s->opt.retry_base_ms ? s->opt.retry_base_ms : 1000;
}

static unsigned pause_retry_ms(const struct sched *s)
{
    return s->opt.pause_retry_ms ? s->opt.pause_retry_ms : 2000;
}

/* ---- the retry timer ---- */

static void slot_wake(struct slot *sl, uint64_t now, uint64_t *next)
{
    if (sl->state != SLOT_BACKOFF)
        return;
    if (sl->due_ms <= now)
        sl->state = SLOT_WAITING;
    else if (sl->due_ms < *next)
        *next = sl->due_ms;
}

/* Moves due slots back to waiting; returns the earliest time anything else is due
 * (UINT64_MAX: nothing). */
static uint64_t wake_due(struct sched *s, uint64_t now)
{
    struct sched_job *j;
    uint64_t next = UINT64_MAX;
    size_t i;
    for (j = s->jobs; j; j = j->next) {
        if (j->finished)
            continue;
        slot_wake(&j->dflt, now, &next);
        for (i = 0; i < j->nslots; i++)
            slot_wake(&j->slots[i], now, &next);
        if (j->paused && j->resume_at < next)
            next = j->resume_at;
    }
    return next;
}

static void on_retry_timer(uv_timer_t *t);

static void retry_arm(struct sched *s)
{
    uint64_t now = uv_now(s->loop), next;
    if (s->closing)
        return;
    next = wake_due(s, now);
    if (next == UINT64_MAX)
        uv_timer_stop(&s->retry_timer);
    else
        uv_timer_start(&s->retry_timer, on_retry_timer, next > now ? next - now : 0, 0);
}

/* Whether the state directory takes a file of SPACE_PROBE_BYTES (written, synced, removed). */
static int space_probe(const struct sched *s, char *err, size_t errlen)
{
    static const char zeros[4096];
    char path[4200];
    size_t done;
    int fd, rc = 0;

    snprintf(path, sizeof path, "%s/meshes/.space-probe", s->state_dir);
    fd = open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
    if (fd < 0) {
        snprintf(err, errlen, "%s: %s", path, strerror(errno));
        return -errno;
    }
    for (done = 0; rc == 0 && done < SPACE_PROBE_BYTES; done += sizeof zeros)
        rc = io_write_all(fd, zeros, sizeof zeros);
    if (rc == 0 && fsync(fd) != 0)
        rc = -errno;
    if (rc != 0)
        snprintf(err, errlen, "state directory %s: %s", s->state_dir, strerror(-rc));
    close(fd);
    unlink(path);
    return rc;
}

/* Tells the job's watchers that it paused or runs again: without it a watcher of a paused job
 * sees nothing and cannot tell a full disk from a slow mesh. */
static void emit_state(struct sched_job *j)
{
    json_t *ev = json_pack("{s:I, s:s}", "job", (json_int_t)j->id, "state",
                           j->paused ? "paused" : "running");
    if (ev && j->paused && json_object_set_new(ev, "paused_reason",
                                               json_string(j->paused_reason)) < 0) {
        json_decref(ev);
        ev = NULL;
    }
    if (!ev) {
        fprintf(stderr, "meshtuned: job %" PRId64 ": state note out of memory\n", j->id);
        return;
    }
    sched_emit(j, "job.state", ev);
}

/* A paused job resumes once the state directory and the database both take writes again and
 * its own pending writes (its geometry file after a restart, its checkpoint) are done. */
static void job_try_resume(struct sched_job *j)
{
    char err[4608]; /* a path of the state directory and strerror */
    /* Its GA is the thread's while it is bred: tried again at the next round. */
    if (j->breeding || space_probe(j->s, err, sizeof err) != 0 ||
        store_write_probe(j->s->store, j->id, err, sizeof err) != 0 ||
        (j->geometry_pending && sched_job_geometry_restore(j, err, sizeof err) != 0) ||
        (j->checkpoint_pending && sched_checkpoint(j, err, sizeof err) != 0) ||
        (j->observed_pending &&
         store_job_set_observed(j->s->store, j->id, (int64_t)j->observed, err, sizeof err) != 0)) {
        j->resume_at = uv_now(j->s->loop) + pause_retry_ms(j->s);
        return;
    }
    j->geometry_pending = 0;
    j->checkpoint_pending = 0;
    j->observed_pending = 0;
    j->paused = 0;
    fprintf(stderr, "meshtuned: job %" PRId64 ": writes work again; resumed (paused: %s)\n",
            j->id, j->paused_reason);
    j->paused_reason[0] = '\0';
    emit_state(j);
}

static void on_retry_timer(uv_timer_t *t)
{
    struct sched *s = t->data;
    struct sched_job *j;
    uint64_t now = uv_now(s->loop);
    if (s->closing)
        return;
    wake_due(s, now);
    for (j = s->jobs; j; j = j->next)
        if (j->paused && !j->finished && j->resume_at <= now)
            job_try_resume(j);
    sched_pump(s);
    retry_arm(s);
}

int sched_fault_init(struct sched *s)
{
    int rc = uv_timer_init(s->loop, &s->retry_timer);
    s->retry_timer.data = s; /* its callbacks' owner */
    return rc;
}

static void on_timer_closed(uv_handle_t *h)
{
    struct sched *s = h->data;
    sched_close_cb *cb = s->close_cb;
    void *data = s->close_data;
    sched_free(s);
    if (cb)
        cb(data);
}

void sched_fault_close(struct sched *s)
{
    /* A breed on the thread pool still uses its job: the last one to return comes back here
     * (sched_breed.c), and the scheduler is freed after it. */
    if (s->breeding > 0 || uv_is_closing((uv_handle_t *)&s->retry_timer))
        return;
    uv_close((uv_handle_t *)&s->retry_timer, on_timer_closed);
}

/* ---- pausing and failing jobs ---- */

void sched_job_pause(struct sched_job *j, const char *what, const char *err)
{
    if (!j->paused) {
        j->paused = 1;
        snprintf(j->paused_reason, sizeof j->paused_reason, "%s: %s", what,
                 err && *err ? err : "failed");
        utf8_scrub(j->paused_reason); /* cut to fit, it must still be text for JSON */
        fprintf(stderr, "meshtuned: job %" PRId64 ": paused: %s\n", j->id, j->paused_reason);
        emit_state(j);
    }
    j->resume_at = uv_now(j->s->loop) + pause_retry_ms(j->s);
    retry_arm(j->s);
}

void sched_job_fail(struct sched_job *j, const char *cause, const char *reason)
{
    if (j->fail_reason)
        return;
    j->fail_reason = sched_strdup(reason && *reason ? reason : "failed");
    j->fail_cause = cause;
    fprintf(stderr, "meshtuned: job %" PRId64 ": fails: %s\n", j->id,
            j->fail_reason ? j->fail_reason : "out of memory");
}

void sched_job_user_text(const struct sched_job *j, const char *text, char *out, size_t outlen)
{
    const char *path =
        json_string_value(json_object_get(json_object_get(j->spec, "geometry"), "path"));
    /* Inline content has no file name the daemon knows: say what it was given. */
    eval_reason_rename(text, j->hash, path ? path : "the submitted geometry", out, outlen);
}

void sched_job_fail_geometry(struct sched_job *j, const char *reason)
{
    char renamed[2048], msg[2200];
    sched_job_user_text(j, reason, renamed, sizeof renamed);
    snprintf(msg, sizeof msg, "the geometry cannot be loaded: %s", renamed);
    sched_job_fail(j, "geometry", msg);
}

void sched_slot_retry(struct sched_job *j, struct slot *sl, const char *reason)
{
    struct sched *s = j->s;
    char msg[1024];
    if (eval_reason_disk_full(reason)) {
        /* Not the evaluation's fault, and not worth a retry until there is room. */
        sl->state = SLOT_WAITING;
        sched_job_pause(j, "an evaluation could not write its mesh", reason);
        return;
    }
    if (sl->retries >= s->opt.max_retries) {
        snprintf(msg, sizeof msg, "an evaluation failed %u times for reasons outside its "
                 "parameters; the last: %s", sl->retries + 1, reason ? reason : "no answer");
        sl->state = SLOT_DONE;
        sched_job_fail(j, "environment", msg);
        return;
    }
    sl->due_ms = uv_now(s->loop) + ((uint64_t)retry_base_ms(s) << sl->retries);
    sl->retries++;
    sl->state = SLOT_BACKOFF;
    fprintf(stderr, "meshtuned: job %" PRId64 ": %s; evaluation retried in %" PRIu64 " ms\n",
            j->id, reason ? reason : "worker failed", sl->due_ms - uv_now(s->loop));
    retry_arm(s);
}
