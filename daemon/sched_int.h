/* sched_int.h: the scheduler's private layout, shared by its files only: scheduler.c (the
 * adapters, jobs' lifecycle, events, submit/resume/cancel), sched_eval.c (generations, the
 * clone cache, tells), sched_reference.c (the reference mesh), sched_dispatch.c (dispatch to
 * the pool, results), sched_finish.c (the end of a job), sched_fault.c (retries, pauses),
 * sched_history.c (what a new GA learns before its first generation: the store's history,
 * warm starts) and sched_breed.c (building generations on libuv's thread pool). Nothing else
 * includes it; the public face is scheduler.h. (The ga/ga_int.h pattern.)
 */
#ifndef DAEMON_SCHED_INT_H
#define DAEMON_SCHED_INT_H

#include <stddef.h>
#include <stdint.h>

#include "../ga/ga.h"
#include "../mesh/metric.h"
#include "scheduler.h"

enum slot_state {
    SLOT_LOOKUP,   /* not yet looked up in the store */
    SLOT_WAITING,  /* not in the store: waits for a worker */
    SLOT_INFLIGHT, /* sent to the pool */
    SLOT_DONE,     /* told (or a GA clone that needs no tell) */
    SLOT_OVER,     /* beyond the job's max_iterations: never evaluated, and the job stops */
    SLOT_BACKOFF,  /* failed for a reason outside its parameters: waits until due_ms, then is
                      SLOT_WAITING again (sched_fault.c) */
};

struct slot {
    double *values; /* the GA's decoded values, copied: the GA reuses its array */
    enum slot_state state;
    unsigned retries;  /* environmental failures so far (eval_cause.h): bounded, backed off */
    uint64_t due_ms;   /* SLOT_BACKOFF: when it may be dispatched again */
    int replace;       /* the store holds an accident under this key: the result replaces it */
    int seeded;
    int adopt;      /* a history clone whose trajectory row is not written yet */
    json_t *params; /* resolved parameter values (what the worker gets), owned */
    char key[65];
};

struct sched_watch {
    struct sched_job *job;
    sched_event_cb *cb;
    void *data;
    struct sched_watch *next;
};

struct sched_job {
    struct sched *s;
    int64_t id;
    char *project;
    int priority;
    json_t *spec;
    char hash[65];
    char *geometry_path;
    struct sched_adapter *ad;
    struct metric_settings metric;
    /* Where candidates come from: the GA, or for a design-space study (studyspec.h) a fixed
     * grid loaded as one generation. Everything else (keys, store, pool, reference) is the
     * same for both. */
    struct ga *ga;
    struct study_run *study;
    size_t nvars;

    struct slot *slots;
    size_t nslots;
    unsigned slots_generation; /* the GA generation the slots belong to */
    size_t inflight;
    int64_t seq;          /* next job_evals sequence number */
    int64_t notes;        /* job.progress notifications sent (their "seq") */
    size_t meshed, cached; /* evaluations meshed by this run / found in the store */
    char last_failure[256]; /* why the latest failed evaluation failed: a failed job says it */
    uint64_t last_pick;   /* round-robin clock value of its last dispatch */

    double best_score;
    int64_t best_eval;
    char *best_mesh;      /* mesh file of best_eval if this run meshed it, else NULL */
    int best_meshing;     /* the final re-mesh of a cached best is in flight */
    int best_remeshed;    /* ... and was tried once: a failure there does not loop */
    int64_t default_eval;
    double default_score;
    /* The reference evaluation: every variable at the mesher's own default (fixed values as
     * the job gives them), i.e. the mesh the engineer gets without meshtune. It is measured
     * first, and its meshing time sets the job's evaluation timeout. */
    struct slot dflt;
    int dflt_resolved, dflt_done;
    /* Whether the reference is an evaluation of its own: 0 when it is the GA's seeded
     * defaults (same clone key), whose tell is then its result, not a second mesh. */
    int ref_counted;
    /* The current generation has slots beyond max_iterations (SLOT_OVER): the job ends once
     * the others are told. */
    int budget_cut;
    unsigned timeout_ms; /* per evaluation; 0 until the reference is measured */

    /* Evaluations this job meshed itself (not found in the cache): on resume, finding one of
     * these again means "told before the crash, as a mesh", so it is told as a mesh again. */
    int64_t *own;
    size_t nown, capown;
    /* Every evaluation in its trajectory (from before a restart, and recorded since): replayed
     * tells are not recorded twice, and a GA clone of an evaluation not in it is one learnt
     * from the history (sched_history.c), recorded when a candidate repeats it. */
    int64_t *seen;
    size_t nseen, capseen;

    /* What the job learns before its first generation (sched_history.c). */
    int fresh_ga;           /* the GA was built new (not from a checkpoint): it observes */
    int history_done;       /* ... and has observed (or had nothing to) */
    int64_t history_before; /* evaluations with a lower id are its history; 0: none */
    size_t observed;        /* evaluations of the history told to the GA (ga_observe) */

    /* Faults (sched_fault.c). fail_reason: the job fails with it once nothing of it is in
     * flight (a geometry that cannot be loaded, or accidents past the retries). paused: a write
     * to the store or the state directory failed (a full disk): nothing is dispatched or told
     * until writes work again, which the retry timer tries every pause_retry_ms. */
    char *fail_reason;
    const char *fail_cause; /* "geometry" or "environment": the failed job's stop_reason */
    int paused;
    char paused_reason[512];
    uint64_t resume_at;     /* paused: when the next attempt to resume is due */
    int checkpoint_pending; /* the last checkpoint write failed: written before resuming */
    /* What the store's checkpoint holds of the GA's history (sched_checkpoint): its first
     * ckpt_history entries, and the first ckpt_changes of ga_history_changes rewritten. */
    size_t ckpt_history, ckpt_changes;
    int geometry_pending;   /* resumed without room for its geometry file: written first */
    int observed_pending;   /* the count of observed evaluations is not stored yet */

    /* Area jobs (sched_area.c): a parent owns one ordinary job per area of its model and
     * never meshes itself; an area's job names its parent (0: an ordinary job). */
    struct sched_area *area;
    int64_t parent;

    /* Breeding (sched_breed.c): while `breeding`, j->ga is being built on libuv's thread pool
     * and nothing on the loop touches it. What the loop shows of it meanwhile (job.get,
     * job.progress, an area's counts) is `breed_stats`, the GA's counters as the breed began;
     * the job neither advances nor ends until the work has returned. */
    int breeding;
    int breed_boundary;     /* the breed completes a generation: checkpointed once bred */
    int checkpoint_due;     /* ... by the pump, once the bred generation is dispatched */
    struct ga_stats breed_stats;
    uv_work_t breed_req;

    int started, cancelled, finished;
    uint64_t started_ms;
    struct sched_watch *watchers;
    struct sched_job *next;
};

/* A study's progress: point i is told once; `recorded` marks the points whose trajectory row a
 * previous run already wrote (a resumed study does not record them twice). */
struct study_run {
    size_t n, told, failures;
    unsigned char *recorded;
};

struct sched {
    uv_loop_t *loop;
    struct pool *pool;
    struct store *store;
    struct sched_options opt;
    char *state_dir;
    struct sched_adapter *adapters;
    size_t nadapters;
    struct sched_job *jobs;
    uint64_t clock;
    int pumping, repump, closing;
    size_t inflight;
    sched_close_cb *close_cb;
    void *close_data; /* close_cb's argument */
    uv_timer_t retry_timer; /* backed-off evaluations and paused jobs (sched_fault.c) */
    size_t breeding;        /* breeds on the thread pool: closing waits for them too */
    /* Tests only (tests/test_scheduler.c); zero in the daemon. breed_inline: breed on the
     * loop inside the call, as before breeding moved off it, so a test can compare the two.
     * breed_hook: called on the thread pool as each breed starts, with the job's id, so a test
     * can hold a breed there and look at the daemon meanwhile. */
    struct {
        int breed_inline;
        void (*breed_hook)(int64_t job, void *data);
        void *breed_data;
    } test;
};

struct eval_ctx {
    struct sched_job *job;
    size_t slot;       /* index in job->slots, or one of the two special slots below */
    char *out_path;    /* where the worker writes the mesh */
};

/* Evaluations that are not GA candidates. */
#define SLOT_BEST ((size_t)-1)    /* the final re-mesh of a best that came from the cache */
#define SLOT_DEFAULT ((size_t)-2) /* the mesher's own defaults: the job's reference mesh */

/* Shared between the files. */
/* Writes j's GA state (a study: how far it got) and best to the store: the head and the
 * history entries new or changed since the last checkpoint, in a transaction of its own (never
 * inside a store group, whose rollback would leave ckpt_history ahead of the store). 0, or a
 * negative code with err (logged). */
int sched_checkpoint(struct sched_job *j, char *err, size_t errlen);
/* What a checkpoint of `ga` writes of its history when the store holds its first `saved`
 * entries and the first `changes_saved` of ga_history_changes: the entries from `saved` on,
 * and the stored ones changed since (an observation a candidate repeated), so that a
 * checkpoint costs what changed since the one before, not the job's age. *seqs backs
 * h->changed_seq; free both with sched_history_delta_free. 0 or SCHED_ENOMEM. */
int sched_history_delta(const struct ga *ga, size_t saved, size_t changes_saved,
                        struct store_history *h, int64_t **seqs);
void sched_history_delta_free(struct store_history *h, int64_t *seqs);
void sched_emit(struct sched_job *j, const char *method, json_t *event);
/* Completes a job.progress note (`event`: job, seq, generation, params, status, score, clone,
 * best_score; stolen) with the job's counters and `reason` (NULL: null) and sends it. */
void sched_emit_progress(struct sched_job *j, json_t *event, const char *reason);
void sched_job_free(struct sched_job *j);
int sched_job_running(const struct sched_job *j);
int sched_budget_spent(const struct sched_job *j);
void sched_job_stats(const struct sched_job *j, struct ga_stats *gs);
uint64_t sched_now_ms(const struct sched *s);
void sched_own_add(struct sched_job *j, int64_t eval_id);
/* A trajectory row was written (or read back at a resume): the live "meshes" (clone 0) or
 * "cached" (clone 1) count it, so they always count the job's rows, as its stored row does. */
void sched_row_count(struct sched_job *j, int clone);
void sched_seen_add(struct sched_job *j, int64_t eval_id);
int sched_values_key(struct sched_job *j, const double *values, char key[65], char *err,
                     size_t errlen);

/* sched_eval.c: generations. */
/* Resolves sl's values (none: the reference design) into sl->params, as the worker will
 * resolve them, and sl->key. 0 or SCHED_EINVAL with err. */
int sched_slot_resolve(struct sched_job *j, struct slot *sl, char *err, size_t errlen);
/* Whether j meshed evaluation `eval_id` itself / has it in its trajectory. */
int sched_own(const struct sched_job *j, int64_t eval_id);
int sched_seen(const struct sched_job *j, int64_t eval_id);
/* Whether evaluation e, found in the store, is this job's own mesh: one it recorded as meshed,
 * or one it meshed whose answer was stored but never told (it came during a shutdown); the
 * latter becomes own from now on. */
int sched_own_found(struct sched_job *j, const struct store_eval *e);
/* Looks sl up in the store: 0 with *e filled (the caller clears it) on a hit j may use;
 * SCHED_ENOTFOUND on a miss (a stored accident or outdated statistics are misses). */
int sched_slot_lookup(struct sched_job *j, struct slot *sl, struct store_eval *e);
/* Tells slot i's result to the GA and records it: `stats` NULL is a failure with `reason`;
 * `meshed`: this job produced it; `mesh_file` (taken) is its mesh or NULL. */
void sched_slot_tell(struct sched_job *j, size_t i, int64_t eval_id,
                     const struct metric_stats *stats, const char *reason, int meshed,
                     int already_recorded, char *mesh_file, const char *mesh_sha256);
/* Whether a slot of the loaded generation still waits for a result (0 also when none is
 * loaded). */
int sched_generation_open(const struct sched_job *j);
/* Marks j running in the store the first time (its row's state and start time); a failed
 * write pauses j and returns -1. */
int sched_job_mark_running(struct sched_job *j);
/* Brings j forward as far as it goes without a worker (generations, clones, its end). */
void sched_job_advance(struct sched_job *j);

/* sched_reference.c: the reference evaluation (struct sched_job's dflt). */
void sched_default_prepare(struct sched_job *j);
void sched_default_lookup(struct sched_job *j);
/* Records the reference's result (`stats` NULL: failed with `reason`); takes `mesh_file`. */
void sched_default_record(struct sched_job *j, int64_t eval_id,
                          const struct metric_stats *stats, double mesh_ms, const char *reason,
                          char *mesh_file);

/* sched_dispatch.c: the pool. */
/* Sends `params` (borrowed) of `slot` (an index, SLOT_BEST or SLOT_DEFAULT) to a worker, its
 * mesh to `out_path` (taken, also on failure). 0 or SCHED_ENOMEM. */
int sched_dispatch(struct sched_job *j, size_t slot, json_t *params, char *out_path);
/* STATE_DIR/meshes/job<id>-<what>.msh (a new string, NULL when out of memory). */
char *sched_mesh_path(const struct sched_job *j, const char *what);

/* sched_finish.c: commits j's end, then sends "job.done" (or pauses j on a failed write). */
void sched_job_finish(struct sched_job *j);

/* sched_breed.c: building j's next generation (or its first) with ga_breed_next on libuv's
 * thread pool; the loop goes on serving everyone meanwhile (j waits: j->breeding). Called
 * when ga_breed_due(j->ga). `boundary`: a tell completed a generation, so j is checkpointed
 * once it is bred (the checkpoint holds the bred generation). Once bred, the scheduler pumps. */
void sched_breed(struct sched_job *j, int boundary);
/* Closing: cancels the breeds not started yet; their jobs resume from the checkpoint before
 * (a restart replays the generation from the store). The scheduler is freed once every breed
 * has returned (sched_fault_close waits for them). */
void sched_breed_close(struct sched *s);

/* sched_history.c: before the first generation of a new GA. */
/* Seeds generation 1 after the defaults job_build seeded: the best of each warm_start job
 * (one that cannot be had refuses the job: err names it), then the spec's "starts" (advice:
 * one repeating a seeded design is left out, none past a full generation 1). */
int sched_seed_designs(struct sched_job *j, char *err, size_t errlen);
void sched_history_observe(struct sched_job *j);
void sched_pump(struct sched *s);
void sched_free(struct sched *s);
void sched_watch_free_all(struct sched_job *j);
char *sched_strdup(const char *p);

/* Creates job `spec` in the store and in memory, not linked yet (scheduler.c); `parent` > 0:
 * an area of that area job (the job limits count the parent only). 0 with *out, or
 * sched_submit's codes. */
int sched_job_create(struct sched *s, json_t *spec, const void *geometry, size_t len,
                     int64_t parent, struct sched_job **out, char *err, size_t errlen);
/* Appends j to the scheduler's jobs. */
void sched_job_link(struct sched *s, struct sched_job *j);

/* sched_area.c: area jobs. */
/* A resumed area job (its spec has "areas"): finds its areas. 0, or -1 with err. */
int sched_area_resume(struct sched_job *j, char *err, size_t errlen);
/* Brings an area job forward: cancels its areas when it is cancelled, assembles the model
 * once every area ended. */
void sched_area_advance(struct sched_job *j);
/* An area's "job.progress" (borrowed) goes to its parent's watchers too, with the area. */
void sched_area_forward(struct sched_job *child, const char *method, const json_t *event);
void sched_area_free(struct sched_area *a);
/* An area job's live progress (`o`, progress_json's object) counts its areas' evaluations. */
void sched_area_progress(const struct sched_job *j, json_t *o);

/* (Re)writes j's geometry file from the store's copy (scheduler.c). 0 or SCHED_ESTORE. */
int sched_job_geometry_restore(struct sched_job *j, char *err, size_t errlen);

/* sched_fault.c: what the scheduler does when something other than the parameters fails. */
int sched_fault_init(struct sched *s);
/* Stops the retry timer and frees the scheduler from its close callback, then calls
 * s->close_cb (a libuv handle is freed only there). Called once nothing is in flight; while a
 * breed is (s->breeding), it does nothing: the last breed to return calls it again. */
void sched_fault_close(struct sched *s);
/* Pauses j: `what` failed with `err` (a failed store write, a full disk). Idempotent. */
void sched_job_pause(struct sched_job *j, const char *what, const char *err);
/* Makes j fail with `reason` (copied) once nothing of it is in flight; `cause` is
 * "geometry" or "environment". The first reason wins. */
void sched_job_fail(struct sched_job *j, const char *cause, const char *reason);
/* `text` with the daemon's and the workers' copies of j's geometry named as the user named it
 * (its path, or "the submitted geometry" for inline content), into out. */
void sched_job_user_text(const struct sched_job *j, const char *text, char *out, size_t outlen);
/* A geometry that cannot be loaded: j fails at once, the reason naming the user's file. */
void sched_job_fail_geometry(struct sched_job *j, const char *reason);
/* An evaluation of slot `sl` failed for a reason outside its parameters: a full disk pauses
 * j, anything else is retried after a backoff, at most opt.max_retries times, and then j
 * fails with the reason. */
void sched_slot_retry(struct sched_job *j, struct slot *sl, const char *reason);

#endif
