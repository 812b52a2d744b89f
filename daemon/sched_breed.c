/* sched_breed.c: building a job's generations on libuv's thread pool (uv_queue_work), so that
 * the loop keeps answering job.get, watches and every other job while a guided generation's
 * Gaussian process is fitted (milliseconds to tens of milliseconds, README). The GA knows
 * nothing of this: the job's GA defers its building (ga_defer_breeding), the loop hands it to
 * a thread when ga_breed_due says so, and ga_breed_next runs there exactly as the inline tell
 * would have, so a job's course does not depend on where, or how fast, it was bred.
 *
 * One rule makes it safe: while j->breeding, the thread owns j->ga and nothing on the loop
 * touches it. Readers get the counters cached as the breed began (sched_job_stats), the job
 * does not advance (sched_job_advance), so it is neither dispatched, checkpointed, finished nor
 * freed; a cancel waits for the work to return (a few milliseconds: a breed is never
 * abandoned halfway), and closing waits for every breed that started. No copy of the GA is
 * needed for that: one through its JSON state would cost the loop some 0.3 ms at 90
 * evaluations, fifty times the hop.
 *
 * Every model-guided breed goes to the pool, also the Parzen ranking's (about 0.4 ms): the hop
 * costs the loop 4-10 us (bench/bench_breed). The paper presets' breeds at generation
 * boundaries (7 us a generation) do not (breed_cheap): the loop's own cost is the same, but
 * the hop also waits for the thread to be scheduled, which on a loaded machine took
 * milliseconds with the job's workers idle. The first breed of the daemon's life also starts
 * libuv's threads (a few ms, once).
 */
#include "scheduler.h"

#include <inttypes.h>
#include <stdio.h>

#include "../ga/ga.h"
#include "../util/batch.h"
#include "sched_int.h"

/* The checkpoint after a breed: at a generation boundary, as the tell checkpointed when it bred
 * inline, and while closing, as sched_close checkpoints every job between generations. A write
 * that fails pauses the job; the GA in memory is right, the store's copy a generation behind
 * (a crash now replays that generation, which the store answers). */
static void breed_checkpoint(struct sched_job *j)
{
    char err[256];
    if (!j->breed_boundary && !j->s->closing)
        return;
    if (sched_checkpoint(j, err, sizeof err) != 0) {
        j->checkpoint_pending = 1;
        sched_job_pause(j, "cannot checkpoint the job", err);
    }
}

/* On a thread of the pool: only j->ga is touched (and the test hook called). */
static void breed_work(uv_work_t *req)
{
    struct sched_job *j = req->data;
    /* SCHED_BATCH: a breed is batch work, the loop is not. Without it, on a machine with no
     * idle core, waking the thread preempted the loop inside uv_queue_work for about the whole
     * breed (bench/bench_breed: 2.2-3.3 ms a generation, 12 ms at worst); with it the call
     * takes microseconds. Nothing else of the daemon runs on libuv's thread pool. */
    batch_thread_enter();
    if (j->s->test.breed_hook)
        j->s->test.breed_hook(j->id, j->s->test.breed_data);
    (void)ga_breed_next(j->ga);
}

/* Back on the loop. UV_ECANCELED: sched_breed_close cancelled it before it started; the GA is
 * left unbred, a state no checkpoint may hold, and the store's checkpoint of the generation
 * before stands: a restart asks that generation again and finds every answer stored. */
static void breed_done(uv_work_t *req, int status)
{
    struct sched_job *j = req->data;
    struct sched *s = j->s;

    j->breeding = 0;
    s->breeding--;
    /* A generation boundary's checkpoint waits for the pump below to have dispatched the new
     * generation: the workers start on it first (sched_pump writes it before anything of the
     * new generation is told, so the store sees the same order). */
    if (status != UV_ECANCELED && j->breed_boundary && !s->closing)
        j->checkpoint_due = 1;
    else if (status != UV_ECANCELED)
        breed_checkpoint(j);
    if (s->closing) {
        if (s->inflight == 0)
            sched_fault_close(s); /* also waits for the other breeds */
        return;
    }
    sched_pump(s);
}

/* Whether a breed at a generation boundary of j is the paper's algorithm (no model-guided
 * pool: "guided" 0 in its GA settings), microseconds: less than the hop to a thread and back,
 * which on a loaded machine waited milliseconds for the thread to get a CPU while the job's
 * workers sat idle. Those are bred on the loop. Generation 1's (boundary 0) still goes to the
 * pool, so that a job submitted or resumed is not brought forward inside the call that makes
 * it (a watcher added right after that call sees everything it does). */
static int breed_cheap(const struct sched_job *j, int boundary)
{
    const json_t *guided = json_object_get(json_object_get(j->spec, "ga"), "guided");
    return boundary && !j->study && json_is_integer(guided) && json_integer_value(guided) == 0;
}

void sched_breed(struct sched_job *j, int boundary)
{
    struct sched *s = j->s;
    int rc;

    j->breed_boundary = boundary;
    if (!s->test.breed_inline && !breed_cheap(j, boundary)) {
        sched_job_stats(j, &j->breed_stats); /* before j->breeding: from the GA itself */
        j->breed_req.data = j;
        rc = uv_queue_work(s->loop, &j->breed_req, breed_work, breed_done);
        if (rc == 0) {
            j->breeding = 1;
            s->breeding++;
            return;
        }
        /* Only arguments libuv refuses fail here; the loop breeds rather than stall the job. */
        fprintf(stderr, "meshtuned: job %" PRId64 ": breeding on the loop: %s\n", j->id,
                uv_strerror(rc));
    }
    (void)ga_breed_next(j->ga);
    /* As breed_done: the checkpoint once the pump that follows has dispatched the generation
     * (every caller pumps next). Not for a test comparing the two ways of breeding, which
     * checkpoints where the tell used to. */
    if (boundary && !s->closing && !s->test.breed_inline)
        j->checkpoint_due = 1;
    else
        breed_checkpoint(j);
}

void sched_breed_close(struct sched *s)
{
    struct sched_job *j;
    for (j = s->jobs; j; j = j->next)
        if (j->breeding)
            (void)uv_cancel((uv_req_t *)&j->breed_req); /* UV_EBUSY: running, waited for */
}
