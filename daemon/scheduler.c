/* scheduler.c: jobs, their GAs, the clone cache and fair dispatch to the pool (scheduler.h).
 *
 * Life of a candidate: the GA asks for a generation; each new parameter set is resolved against
 * the adapter's space, keyed (clone_key.h) and looked up in the store. A hit is told at once (a
 * clone: no meshing); a miss waits for a free worker. Workers are shared by round robin among
 * the jobs of the highest priority that have work, so two jobs progress side by side. The tell
 * that completes a generation breeds the next one, and the GA state is checkpointed then.
 *
 * Crash safety rests on two facts: every evaluation is committed to the store the moment its
 * answer arrives, and a checkpoint is the GA state at a generation boundary. A restarted daemon
 * reloads the checkpoint, asks for the same generation again (same seed, same state), and finds
 * every candidate that was already evaluated in the store, so nothing committed is meshed twice
 * and the GA sees exactly the scores it would have seen.
 */
#include "scheduler.h"

#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "../ga/ga.h"
#include "../mesh/metric.h"
#include "../mesh/metric_json.h"
#include "../mesh/msh.h"
#include "../mesh/sha256.h"
#include "../proto/jobspec.h"
#include "../proto/studyspec.h"
#include "clone_key.h"

enum slot_state {
    SLOT_LOOKUP,   /* not yet looked up in the store */
    SLOT_WAITING,  /* not in the store: waits for a worker */
    SLOT_INFLIGHT, /* sent to the pool */
    SLOT_DONE,     /* told (or a GA clone that needs no tell) */
};

struct slot {
    double *values; /* the GA's decoded values, copied: the GA reuses its array */
    enum slot_state state;
    unsigned retries;
    int seeded;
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
    int dflt_done;
    unsigned timeout_ms; /* per evaluation; 0 until the reference is measured */

    /* Evaluations this job meshed itself (not found in the cache): on resume, finding one of
     * these again means "told before the crash, as a mesh", so it is told as a mesh again. */
    int64_t *own;
    size_t nown, capown;
    /* Every evaluation in its trajectory before a restart: replayed tells are not recorded
     * twice. */
    int64_t *seen;
    size_t nseen;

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
};

struct eval_ctx {
    struct sched_job *job;
    size_t slot;       /* index in job->slots, or one of the two special slots below */
    char *out_path;    /* where the worker writes the mesh */
};

/* Evaluations that are not GA candidates. */
#define SLOT_BEST ((size_t)-1)    /* the final re-mesh of a best that came from the cache */
#define SLOT_DEFAULT ((size_t)-2) /* the mesher's own defaults: the job's reference mesh */

static void pump(struct sched *s);
static void own_add(struct sched_job *j, int64_t eval_id);

/* ---- small helpers ---- */

static char *xstrdup(const char *p)
{
    return p ? strdup(p) : NULL;
}

static int mkdir_p(const char *path)
{
    char buf[4096];
    size_t i, n = strlen(path);
    if (n >= sizeof buf)
        return -ENAMETOOLONG;
    memcpy(buf, path, n + 1);
    for (i = 1; i <= n; i++)
        if (buf[i] == '/' || buf[i] == '\0') {
            char c = buf[i];
            buf[i] = '\0';
            if (mkdir(buf, 0700) != 0 && errno != EEXIST)
                return -errno;
            buf[i] = c;
        }
    return 0;
}

static uint64_t now_ms(const struct sched *s)
{
    return uv_now(s->loop);
}

/* ---- adapters ---- */

int sched_add_adapter(struct sched *s, const char *name, json_t *describe, unsigned workers,
                      char *err, size_t errlen)
{
    json_t *params = json_object_get(describe, "parameters");
    const char *version = json_string_value(json_object_get(describe, "version"));
    struct sched_adapter *na, *a;
    size_t i;

    if (!json_is_array(params) || !version) {
        snprintf(err, errlen, "adapter %s: describe answer lacks \"version\" or \"parameters\"",
                 name);
        return SCHED_EINVAL;
    }
    na = realloc(s->adapters, (s->nadapters + 1) * sizeof(*na));
    if (!na)
        return SCHED_ENOMEM;
    s->adapters = na;
    a = &na[s->nadapters];
    memset(a, 0, sizeof(*a));
    a->space.params = calloc(json_array_size(params) + 1, sizeof(struct adapter_param));
    if (!a->space.params)
        return SCHED_ENOMEM;
    for (i = 0; i < json_array_size(params); i++) {
        char perr[256];
        if (space_param_from_json(json_array_get(params, i), &a->space.params[i], perr,
                                  sizeof perr) != 0) {
            snprintf(err, errlen, "adapter %s: parameter %zu: %s", name, i, perr);
            space_free(&a->space);
            return SCHED_EINVAL;
        }
        a->space.n = i + 1;
    }
    a->name = xstrdup(name);
    a->version = xstrdup(version);
    a->describe = json_incref(describe);
    a->workers = workers ? workers : 1;
    a->timeout_ms = (unsigned)json_integer_value(
        json_object_get(json_object_get(describe, "limits"), "timeout_ms"));
    s->nadapters++;
    return 0;
}

const struct sched_adapter *sched_find_adapter(const struct sched *s, const char *name)
{
    size_t i;
    for (i = 0; name && i < s->nadapters; i++)
        if (!strcmp(s->adapters[i].name, name))
            return &s->adapters[i];
    return NULL;
}

json_t *sched_adapters_json(const struct sched *s)
{
    json_t *a = json_array();
    size_t i;
    for (i = 0; a && i < s->nadapters; i++) {
        json_t *d = json_deep_copy(s->adapters[i].describe);
        json_object_del(d, "status");
        json_object_del(d, "id");
        json_object_set_new(d, "name", json_string(s->adapters[i].name));
        json_object_set_new(d, "instances", json_integer(s->adapters[i].workers));
        json_array_append_new(a, d);
    }
    return a;
}

/* ---- lifecycle ---- */

int sched_new(struct sched **out, uv_loop_t *loop, struct pool *pool, struct store *store,
              const struct sched_options *opt, char *err, size_t errlen)
{
    struct sched *s = calloc(1, sizeof(*s));
    char dir[4096];
    int rc;

    if (!s)
        return SCHED_ENOMEM;
    s->loop = loop;
    s->pool = pool;
    s->store = store;
    s->opt = *opt;
    if (!s->opt.max_queued)
        s->opt.max_queued = 64;
    if (!s->opt.max_per_project)
        s->opt.max_per_project = 16;
    if (!s->opt.max_retries)
        s->opt.max_retries = 2;
    s->state_dir = xstrdup(opt->state_dir);
    s->opt.state_dir = s->state_dir;
    snprintf(dir, sizeof dir, "%s/geometries", s->state_dir);
    if ((rc = mkdir_p(dir)) == 0) {
        snprintf(dir, sizeof dir, "%s/meshes", s->state_dir);
        rc = mkdir_p(dir);
    }
    if (rc < 0) {
        snprintf(err, errlen, "cannot create %s: %s", dir, strerror(-rc));
        free(s->state_dir);
        free(s);
        return SCHED_EINVAL;
    }
    *out = s;
    return 0;
}

static void watch_free_all(struct sched_job *j)
{
    while (j->watchers) {
        struct sched_watch *w = j->watchers;
        j->watchers = w->next;
        free(w);
    }
}

static void job_free(struct sched_job *j)
{
    size_t i;
    for (i = 0; i < j->nslots; i++) {
        free(j->slots[i].values);
        json_decref(j->slots[i].params);
    }
    free(j->slots);
    json_decref(j->dflt.params);
    json_decref(j->spec);
    if (j->best_mesh) {
        unlink(j->best_mesh);
        free(j->best_mesh);
    }
    ga_free(j->ga);
    if (j->study) {
        free(j->study->recorded);
        free(j->study);
    }
    free(j->own);
    free(j->seen);
    free(j->project);
    free(j->geometry_path);
    watch_free_all(j);
    free(j);
}

static void sched_free(struct sched *s)
{
    size_t i;
    while (s->jobs) {
        struct sched_job *j = s->jobs;
        s->jobs = j->next;
        job_free(j);
    }
    for (i = 0; i < s->nadapters; i++) {
        free(s->adapters[i].name);
        free(s->adapters[i].version);
        space_free(&s->adapters[i].space);
        json_decref(s->adapters[i].describe);
    }
    free(s->adapters);
    free(s->state_dir);
    free(s);
}

static void checkpoint(struct sched_job *j);

void sched_close(struct sched *s, sched_close_cb *cb)
{
    struct sched_job *j;
    s->closing = 1;
    s->close_cb = cb;
    for (j = s->jobs; j; j = j->next)
        if (!j->finished && j->ga)
            checkpoint(j);
    if (s->inflight == 0) {
        sched_close_cb *c = s->close_cb;
        sched_free(s);
        if (c)
            c(NULL);
    }
}

/* ---- events ---- */

static void emit(struct sched_job *j, const char *method, json_t *event)
{
    struct sched_watch *w;
    for (w = j->watchers; w; w = w->next)
        w->cb(method, event, w->data);
    json_decref(event);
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

/* The candidate source's counters: the GA's, or a study's (every point is one evaluation). */
static void job_stats(const struct sched_job *j, struct ga_stats *gs)
{
    if (!j->study) {
        ga_stats(j->ga, gs);
        return;
    }
    memset(gs, 0, sizeof(*gs));
    gs->generation = j->study->told < j->study->n ? 0 : 1;
    gs->meshes = j->study->told;
    gs->failures = j->study->failures;
}

/* Whether the candidate source has more to give. */
static int job_running(const struct sched_job *j)
{
    return j->study ? j->study->told < j->study->n : ga_done(j->ga) == GA_RUNNING;
}

static json_t *progress_json(const struct sched_job *j)
{
    struct ga_stats gs;
    const char *state = j->finished ? "done" : j->started ? "running" : "queued";
    json_t *o;
    job_stats(j, &gs);
    o = json_pack("{s:I, s:s, s:s, s:i, s:I, s:I, s:I, s:I, s:I, s:I, s:o, s:o, s:f, s:I}",
                     "job", (json_int_t)j->id, "state", state, "project", j->project,
                     "generation", (int)gs.generation, "evaluations", (json_int_t)gs.meshes,
                     "meshes", (json_int_t)j->meshed, "cached", (json_int_t)j->cached,
                     "clones", (json_int_t)gs.clones, "failures",
                     (json_int_t)gs.failures, "max_iterations",
                     json_integer_value(json_object_get(json_object_get(j->spec, "ga"),
                                                        "max_iterations")),
                     "best_score", isfinite(j->best_score) ? json_real(j->best_score) : json_null(),
                     "default_score",
                     isfinite(j->default_score) ? json_real(j->default_score) : json_null(),
                     "elapsed_s", (double)(now_ms(j->s) - j->started_ms) / 1000.0, "inflight",
                     (json_int_t)j->inflight);
    if (o && j->study)
        json_object_set_new(o, "study_points", json_integer((json_int_t)j->study->n));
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

/* ---- building a job from its spec ---- */

static const char *geometry_ext(const char *format)
{
    static const char *known[] = {"geo", "step", "stp", "brep", "iges", "igs", "in2d", "msh"};
    size_t i;
    for (i = 0; format && i < sizeof(known) / sizeof(known[0]); i++)
        if (!strcmp(format, known[i]))
            return known[i];
    return "dat";
}

/* Writes the geometry under state_dir/geometries/<hash>.<ext> (once: the name is its content)
 * and records its path in the job. */
static int job_geometry_file(struct sched_job *j, const void *data, size_t len, char *err,
                             size_t errlen)
{
    const char *fmt = json_string_value(json_object_get(json_object_get(j->spec, "geometry"),
                                                        "format"));
    char path[4096], tmp[4200];
    struct stat st;
    FILE *f;

    snprintf(path, sizeof path, "%s/geometries/%s.%s", j->s->state_dir, j->hash,
             geometry_ext(fmt));
    j->geometry_path = xstrdup(path);
    if (stat(path, &st) == 0 && (size_t)st.st_size == len)
        return 0;
    if (!data) {
        snprintf(err, errlen, "geometry %s is neither on disk nor given", j->hash);
        return SCHED_ESTORE;
    }
    /* Written aside and renamed: a worker never sees half a file. */
    snprintf(tmp, sizeof tmp, "%s.tmp%d", path, (int)getpid());
    f = fopen(tmp, "wb");
    if (!f || fwrite(data, 1, len, f) != len || fclose(f) != 0 || rename(tmp, path) != 0) {
        snprintf(err, errlen, "cannot write %s: %s", path, strerror(errno));
        if (f)
            unlink(tmp);
        return SCHED_ESTORE;
    }
    return 0;
}

/* Builds the in-memory job for `spec`. With `state` (a checkpoint) the GA resumes from it;
 * otherwise a new GA is seeded with the mesher's defaults. */
static int job_build(struct sched *s, int64_t id, json_t *spec, const json_t *state,
                     const void *geometry, size_t len, struct sched_job **out, char *err,
                     size_t errlen)
{
    struct sched_job *j = calloc(1, sizeof(*j));
    struct ga_var gv[JOBSPEC_MAX_VARIABLES];
    struct ga_config cfg;
    struct ga_space space;
    const char *hash = json_string_value(json_object_get(json_object_get(spec, "geometry"),
                                                         "sha256"));
    size_t snx, sny;
    int rc = SCHED_ENOMEM;

    if (!j)
        return SCHED_ENOMEM;
    j->s = s;
    j->id = id;
    j->spec = json_incref(spec);
    j->project = xstrdup(json_string_value(json_object_get(spec, "project")));
    if (!j->project)
        j->project = xstrdup("default");
    j->priority = (int)json_integer_value(json_object_get(spec, "priority"));
    j->best_score = INFINITY;
    j->default_score = NAN;
    j->best_eval = j->default_eval = -1;
    j->started_ms = now_ms(s);
    j->ad = (struct sched_adapter *)sched_find_adapter(
        s, json_string_value(json_object_get(spec, "adapter")));
    if (!j->ad) {
        snprintf(err, errlen, "adapter: unknown adapter '%s'",
                 json_string_value(json_object_get(spec, "adapter")));
        rc = SCHED_EADAPTER;
        goto fail;
    }
    if (!hash || strlen(hash) != 64) {
        snprintf(err, errlen, "geometry.sha256: missing");
        rc = SCHED_EINVAL;
        goto fail;
    }
    memcpy(j->hash, hash, 65);
    metric_settings_default(&j->metric);
    if (json_object_get(spec, "metric") &&
        metric_settings_from_json(json_object_get(spec, "metric"), &j->metric, err, errlen) !=
            0) {
        rc = SCHED_EINVAL;
        goto fail;
    }
    if (jobspec_ga_space(spec, gv, JOBSPEC_MAX_VARIABLES, &j->nvars) != 0 || !j->nvars ||
        jobspec_ga_config(spec, &cfg) != 0) {
        snprintf(err, errlen, "variables: the job spec is not a normalized spec");
        rc = SCHED_EINVAL;
        goto fail;
    }
    if ((rc = job_geometry_file(j, geometry, len, err, errlen)) < 0)
        goto fail;

    if (studyspec_points(spec, &snx, &sny)) {
        /* A study: the grid is its whole candidate list; a checkpoint holds nothing it needs
         * (its committed points are found in the store). */
        rc = SCHED_ENOMEM;
        if (!(j->study = calloc(1, sizeof(*j->study))))
            goto fail;
        j->study->n = snx * sny;
        if (!(j->study->recorded = calloc(j->study->n, 1)))
            goto fail;
        if (j->nvars != 2) {
            snprintf(err, errlen, "study: a study spec has exactly two variables");
            rc = SCHED_EINVAL;
            goto fail;
        }
    } else if (state) {
        j->ga = ga_from_json(state, err, errlen);
        if (!j->ga) {
            rc = SCHED_EINVAL;
            goto fail;
        }
    } else {
        double x[JOBSPEC_MAX_VARIABLES];
        space.vars = gv;
        space.nvars = j->nvars;
        j->ga = ga_new(&space, &cfg, (uint64_t)json_integer_value(json_object_get(spec, "seed")),
                       err, errlen);
        if (!j->ga) {
            rc = SCHED_EINVAL;
            goto fail;
        }
        /* The defaults are always a candidate: the result is never worse than the mesh the
         * engineer would get without meshtune, and it is the reference the result shows. A
         * job that narrowed a variable so that its default lies outside still gets the
         * nearest design in range (jobspec_default_values clamps it). */
        if (jobspec_default_values(spec, x) >= 0 && ga_seed_design(j->ga, x, err, errlen) != 0) {
            rc = SCHED_EINVAL;
            goto fail;
        }
    }
    *out = j;
    return 0;
fail:
    job_free(j);
    return rc;
}

static void job_link(struct sched *s, struct sched_job *j)
{
    struct sched_job **p = &s->jobs;
    while (*p)
        p = &(*p)->next;
    *p = j;
}

static size_t active_jobs(const struct sched *s, const char *project)
{
    const struct sched_job *j;
    size_t n = 0;
    for (j = s->jobs; j; j = j->next)
        if (!j->finished && (!project || !strcmp(j->project, project)))
            n++;
    return n;
}

int sched_submit(struct sched *s, json_t *spec, const void *geometry, size_t len, int64_t *id,
                 char *err, size_t errlen)
{
    const char *project = json_string_value(json_object_get(spec, "project"));
    const char *format =
        json_string_value(json_object_get(json_object_get(spec, "geometry"), "format"));
    struct sched_job *j;
    char hash[65];
    json_t *stored;
    int rc;

    if (s->closing) {
        snprintf(err, errlen, "the server is shutting down");
        return SCHED_ELIMIT;
    }
    if (active_jobs(s, NULL) >= s->opt.max_queued) {
        snprintf(err, errlen, "too many jobs: %zu are queued or running (limit %zu)",
                 active_jobs(s, NULL), s->opt.max_queued);
        return SCHED_ELIMIT;
    }
    if (active_jobs(s, project ? project : "default") >= s->opt.max_per_project) {
        snprintf(err, errlen, "project '%s' has %zu jobs queued or running (limit %zu)",
                 project ? project : "default", s->opt.max_per_project, s->opt.max_per_project);
        return SCHED_ELIMIT;
    }
    sha256_hex(geometry, len, hash);
    stored = json_deep_copy(spec);
    if (!stored)
        return SCHED_ENOMEM;
    json_object_set_new(json_object_get(stored, "geometry"), "sha256", json_string(hash));
    json_object_del(json_object_get(stored, "geometry"), "content");
    json_object_del(json_object_get(stored, "geometry"), "content_base64");
    if (store_geometry_put(s->store, hash, format ? format : "dat", geometry, len, err,
                           errlen) != 0) {
        json_decref(stored);
        return SCHED_ESTORE;
    }
    /* Validate everything before the job exists in the store: a job row is only ever created
     * for a spec that can run. */
    if ((rc = job_build(s, 0, stored, NULL, geometry, len, &j, err, errlen)) < 0) {
        json_decref(stored);
        return rc;
    }
    if (store_job_create(s->store, j->project, j->priority, stored, hash, j->ad->name, &j->id,
                         err, errlen) != 0) {
        json_decref(stored);
        job_free(j);
        return SCHED_ESTORE;
    }
    json_decref(stored);
    *id = j->id;
    job_link(s, j);
    pump(s);
    return 0;
}

int sched_resume(struct sched *s, char *err, size_t errlen)
{
    json_t *jobs = NULL, *row;
    size_t i;

    if (store_jobs_unfinished(s->store, &jobs, err, errlen) != 0)
        return SCHED_ESTORE;
    json_array_foreach(jobs, i, row) {
        struct sched_job *j;
        char jerr[512];
        int64_t id = json_integer_value(json_object_get(row, "id"));
        json_t *spec = json_object_get(row, "spec"), *cp = json_object_get(row, "checkpoint");
        json_t *evals = json_object_get(row, "evals"), *e;
        size_t k;
        char *geo = NULL;
        size_t glen = 0;
        const char *hash = json_string_value(json_object_get(json_object_get(spec, "geometry"),
                                                             "sha256"));
        if (hash)
            store_geometry_get(s->store, hash, &geo, &glen, NULL, jerr, sizeof jerr);
        if (job_build(s, id, spec, json_is_object(cp) ? cp : NULL, geo, glen, &j, jerr,
                      sizeof jerr) != 0) {
            free(geo);
            store_job_set_state(s->store, id, "failed", NULL, jerr, NULL, 0);
            fprintf(stderr, "meshtuned: job %" PRId64 " cannot resume: %s\n", id, jerr);
            continue;
        }
        free(geo);
        j->best_eval = json_is_integer(json_object_get(row, "best_eval"))
                           ? json_integer_value(json_object_get(row, "best_eval"))
                           : -1;
        if (json_is_number(json_object_get(row, "best_score")))
            j->best_score = json_number_value(json_object_get(row, "best_score"));
        if (json_is_integer(json_object_get(row, "default_eval")))
            j->default_eval = json_integer_value(json_object_get(row, "default_eval"));
        j->seen = calloc(json_array_size(evals) + 1, sizeof(int64_t));
        json_array_foreach(evals, k, e) {
            int64_t seq = json_integer_value(json_object_get(e, "seq"));
            int64_t eid = json_integer_value(json_object_get(e, "eval_id"));
            if (seq >= j->seq)
                j->seq = seq + 1;
            if (j->seen)
                j->seen[j->nseen++] = eid;
            if (!json_is_true(json_object_get(e, "clone")))
                own_add(j, eid);
            if (j->study) {
                json_int_t g = json_integer_value(json_object_get(e, "generation"));
                if (g >= 1 && (size_t)g <= j->study->n)
                    j->study->recorded[g - 1] = 1;
            }
            if (j->default_eval >= 0 && eid == j->default_eval &&
                json_is_number(json_object_get(e, "score")))
                j->default_score = json_number_value(json_object_get(e, "score"));
        }
        job_link(s, j);
        fprintf(stderr, "meshtuned: job %" PRId64 " resumed (%s)\n", id,
                json_is_object(cp) ? "from its last checkpoint" : "from the start");
    }
    json_decref(jobs);
    (void)err;
    pump(s);
    return 0;
}

int sched_cancel(struct sched *s, int64_t id, char *err, size_t errlen)
{
    struct sched_job *j;
    for (j = s->jobs; j; j = j->next)
        if (j->id == id && !j->finished) {
            j->cancelled = 1;
            pump(s);
            return 0;
        }
    snprintf(err, errlen, "job %" PRId64 " is not queued or running", id);
    return SCHED_ENOTFOUND;
}

/* ---- generations ---- */

static void checkpoint(struct sched_job *j)
{
    /* A study's "checkpoint" only records how far it got (and its best): resuming needs
     * nothing but the spec and the store. */
    json_t *state = j->study ? json_pack("{s:I}", "study_points_told", (json_int_t)j->study->told)
                             : ga_to_json(j->ga);
    struct ga_stats gs;
    char err[256];
    job_stats(j, &gs);
    if (!state ||
        store_job_checkpoint(j->s->store, j->id, (int)gs.generation, state,
                             j->best_eval < 0 ? 0 : j->best_eval,
                             isfinite(j->best_score) ? j->best_score : NAN, err,
                             sizeof err) != 0)
        fprintf(stderr, "meshtuned: job %" PRId64 ": checkpoint failed: %s\n", j->id,
                state ? err : "out of memory");
    json_decref(state);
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
static int study_slots_load(struct sched_job *j)
{
    size_t i, n = j->study->n;
    j->slots_generation = 1;
    if (j->study->told >= n)
        return 0;
    if (!(j->slots = calloc(n, sizeof(*j->slots))))
        return SCHED_ENOMEM;
    j->nslots = n;
    for (i = 0; i < n; i++) {
        struct slot *sl = &j->slots[i];
        if (!(sl->values = malloc(2 * sizeof(double))))
            return SCHED_ENOMEM;
        if (studyspec_point(j->spec, i, sl->values) != 0)
            return SCHED_EINVAL;
        sl->state = SLOT_LOOKUP;
    }
    return 0;
}

/* Copies the GA's current generation into slots. Returns 0, or a negative code. */
static int slots_load(struct sched_job *j)
{
    const struct ga_candidate *c;
    struct ga_stats gs;
    size_t n, i;

    slots_clear(j);
    if (j->study)
        return study_slots_load(j);
    if (ga_ask(j->ga, &c, &n) != 0)
        return SCHED_EINVAL;
    ga_stats(j->ga, &gs);
    j->slots_generation = gs.generation;
    if (n == 0)
        return 0;
    j->slots = calloc(n, sizeof(*j->slots));
    if (!j->slots)
        return SCHED_ENOMEM;
    j->nslots = n;
    for (i = 0; i < n; i++) {
        struct slot *sl = &j->slots[i];
        sl->values = malloc(j->nvars * sizeof(double));
        if (!sl->values)
            return SCHED_ENOMEM;
        memcpy(sl->values, c[i].values, j->nvars * sizeof(double));
        sl->seeded = c[i].seeded;
        sl->state = c[i].clone != GA_CLONE_NONE || c[i].told ? SLOT_DONE : SLOT_LOOKUP;
    }
    return 0;
}

/* The parameter values of slot i, resolved as the worker will resolve them, and its key. */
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
static int slot_resolve(struct sched_job *j, struct slot *sl, char *err, size_t errlen)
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
    rc = clone_key(j->hash, j->ad->name, j->ad->version, keyed, sl->key, err, errlen);
    json_decref(keyed);
    return rc == 0 ? 0 : SCHED_EINVAL;
}

static int own_eval(const struct sched_job *j, int64_t eval_id)
{
    size_t i;
    for (i = 0; i < j->nown; i++)
        if (j->own[i] == eval_id)
            return 1;
    return 0;
}

static int seen_eval(const struct sched_job *j, int64_t eval_id)
{
    size_t i;
    for (i = 0; i < j->nseen; i++)
        if (j->seen[i] == eval_id)
            return 1;
    return 0;
}

static void own_add(struct sched_job *j, int64_t eval_id)
{
    if (j->nown == j->capown) {
        size_t nc = j->capown ? 2 * j->capown : 32;
        int64_t *no = realloc(j->own, nc * sizeof(*no));
        if (!no)
            return;
        j->own = no;
        j->capown = nc;
    }
    j->own[j->nown++] = eval_id;
}

static void job_finish(struct sched_job *j);

/* Tells slot i's result to the GA and records it. `stats` NULL means a failure with `reason`.
 * `meshed` says whether this job produced the mesh (else it came from the cache). */
static void slot_tell(struct sched_job *j, size_t i, int64_t eval_id,
                      const struct metric_stats *stats, const char *reason, int meshed,
                      int already_recorded, char *mesh_file)
{
    struct slot *sl = &j->slots[i];
    struct metric_score sc;
    struct ga_stats gs;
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
    } else if (reason) {
        snprintf(j->last_failure, sizeof j->last_failure, "%s", reason);
    }
    sl->state = SLOT_DONE;
    if (!already_recorded && eval_id >= 0)
        store_job_eval_add(j->s->store, j->id, j->seq++, (int)gen, eval_id, !meshed,
                           stats ? score : NAN, err, sizeof err);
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
    if (meshed)
        j->meshed++;
    else
        j->cached++;
    if (j->study) {
        j->study->told++;
        j->study->failures += !stats;
        j->study->recorded[i] = 1;
    } else if (ga_tell(j->ga, i, stats ? score : 0.0, !stats, 0, err, sizeof err) != 0) {
        fprintf(stderr, "meshtuned: job %" PRId64 ": tell failed: %s\n", j->id, err);
    }
    job_stats(j, &gs);
    if (ev) {
        if (reason)
            json_object_set_new(ev, "reason", json_string(reason));
        json_object_set_new(ev, "evaluations", json_integer((json_int_t)gs.meshes));
        json_object_set_new(ev, "meshes", json_integer((json_int_t)j->meshed));
        json_object_set_new(ev, "cached", json_integer((json_int_t)j->cached));
        json_object_set_new(ev, "clones", json_integer((json_int_t)gs.clones));
        json_object_set_new(ev, "failures", json_integer((json_int_t)gs.failures));
        json_object_set_new(ev, "max_iterations",
                            json_deep_copy(json_object_get(json_object_get(j->spec, "ga"),
                                                           "max_iterations")));
        json_object_set_new(ev, "elapsed_s",
                            json_real((double)(now_ms(j->s) - j->started_ms) / 1000.0));
        emit(j, "job.progress", ev);
    }
    /* The tell that completes a generation breeds the next: checkpoint at that boundary. */
    if (j->study ? !job_running(j) : (gs.generation != gen || !job_running(j))) {
        slots_clear(j);
        checkpoint(j);
    }
}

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

static int read_file(const char *path, char **buf, size_t *len);

static void default_record(struct sched_job *j, int64_t eval_id,
                           const struct metric_stats *stats, double mesh_ms, const char *reason,
                           char *mesh_file)
{
    struct metric_score sc;
    char err[256];
    json_t *ev;
    j->dflt_done = 1;
    j->dflt.state = SLOT_DONE;
    if (stats) {
        metric_score(stats, &j->metric, &sc);
        j->default_score = sc.total;
    } else if (reason) {
        snprintf(j->last_failure, sizeof j->last_failure, "%s", reason);
    }
    j->default_eval = eval_id;
    if (eval_id > 0) {
        store_job_set_default_eval(j->s->store, j->id, eval_id, j->default_score, err,
                                   sizeof err);
        /* In the trajectory as generation 0, so the result and the plots can show it. */
        if (!seen_eval(j, eval_id))
            store_job_eval_add(j->s->store, j->id, j->seq++, 0, eval_id, !own_eval(j, eval_id),
                               stats ? j->default_score : NAN, err, sizeof err);
    }
    /* pictures: keep the reference mesh for `meshtune compare` (best effort: a job without
     * it still runs, and compare says the default mesh is missing). */
    if (stats && mesh_file && eval_id > 0) {
        char *buf;
        size_t len;
        if (read_file(mesh_file, &buf, &len) == 0) {
            store_job_set_default_mesh(j->s->store, j->id, buf, len, err, sizeof err);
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
                   own_eval(j, eval_id) ? json_null() : json_string("store"), "best_score",
                   isfinite(j->best_score) ? json_real(j->best_score) : json_null());
    if (ev && reason)
        json_object_set_new(ev, "reason", json_string(reason));
    if (ev)
        emit(j, "job.progress", ev);
}

/* Looks the reference design up; on a miss it waits for a worker like any candidate. */
static void default_lookup(struct sched_job *j)
{
    struct store_eval e;
    char err[512];
    if (j->dflt_done || j->dflt.state != SLOT_LOOKUP)
        return;
    if (slot_resolve(j, &j->dflt, err, sizeof err) != 0) {
        default_record(j, -1, NULL, NAN, err, NULL);
        return;
    }
    if (store_eval_lookup(j->s->store, j->dflt.key, &e, err, sizeof err) == 0) {
        default_record(j, e.id, e.status == STORE_EVAL_OK ? &e.stats : NULL, e.mesh_ms,
                       e.reason, NULL);
        store_eval_clear(&e);
        return;
    }
    j->dflt.state = SLOT_WAITING;
}

/* Looks every new candidate of the current generation up in the store; tells the hits. */
static void job_lookups(struct sched_job *j)
{
    size_t i;
    for (i = 0; i < j->nslots; i++) {
        struct slot *sl = &j->slots[i];
        struct store_eval e;
        char err[512];
        int rc;
        if (sl->state != SLOT_LOOKUP)
            continue;
        if (slot_resolve(j, sl, err, sizeof err) != 0) {
            /* A value the space refuses cannot be meshed: a failure, not a crash. */
            slot_tell(j, i, -1, NULL, err, 1, 1, NULL);
            return; /* slots may have been reloaded */
        }
        rc = store_eval_lookup(j->s->store, sl->key, &e, err, sizeof err);
        if (rc == 0) {
            int mine = own_eval(j, e.id);
            int seen = seen_eval(j, e.id);
            if (e.status == STORE_EVAL_OK)
                slot_tell(j, i, e.id, &e.stats, NULL, mine, seen, NULL);
            else
                slot_tell(j, i, e.id, NULL, e.reason, mine, seen, NULL);
            store_eval_clear(&e);
            return; /* the tell may have completed the generation */
        }
        sl->state = SLOT_WAITING;
    }
}

/* Brings a job forward as far as it goes without a worker: loads generations, answers clones,
 * finishes it. Loops because a generation of cache hits completes at once. */
static void job_advance(struct sched_job *j)
{
    size_t guard = 0;
    while (!j->finished && guard++ < 100000) {
        size_t i, open = 0;
        if (j->cancelled || !job_running(j)) {
            if (j->inflight == 0 && !j->best_meshing)
                job_finish(j);
            return;
        }
        if (!j->nslots) {
            if (slots_load(j) != 0) {
                j->cancelled = 1;
                continue;
            }
            if (!j->nslots)
                continue; /* GA done */
        }
        if (!j->started) {
            char err[256];
            j->started = 1;
            store_job_set_state(j->s->store, j->id, "running", NULL, NULL, err, sizeof err);
        }
        default_lookup(j);
        job_lookups(j);
        if (!j->nslots)
            continue; /* a generation completed: load the next */
        for (i = 0; i < j->nslots; i++)
            open += j->slots[i].state == SLOT_LOOKUP;
        if (!open)
            return; /* waiting for workers */
    }
}

/* ---- dispatch ---- */

static void on_result(const struct pool_result *r, void *data);

static int job_has_waiting(const struct sched_job *j, size_t *slot)
{
    size_t i;
    if (j->finished || j->cancelled)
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

static int dispatch(struct sched_job *j, size_t slot, json_t *params, char *out_path)
{
    struct eval_ctx *ctx = calloc(1, sizeof(*ctx));
    json_t *req;
    if (!ctx) {
        free(out_path);
        return SCHED_ENOMEM;
    }
    ctx->job = j;
    ctx->slot = slot;
    ctx->out_path = out_path;
    req = json_pack("{s:s, s:{s:s, s:s}, s:O, s:{s:o, s:o}, s:{s:s, s:b}}", "op", "mesh",
                    "geometry", "path", j->geometry_path, "sha256", j->hash, "params", params,
                    "metric", "size", j->metric.size > 0 ? json_real(j->metric.size) : json_null(),
                    "max_edge", j->metric.max_edge > 0 ? json_real(j->metric.max_edge)
                                                       : json_null(),
                    "output", "path", out_path, "binary", 0);
    if (req && j->timeout_ms)
        json_object_set_new(req, "timeout_ms", json_integer(j->timeout_ms));
    /* The worker measures the regional metrics with the mesh, so it needs their definitions. */
    if (req && j->metric.nregions)
        json_object_set_new(json_object_get(req, "metric"), "regions",
                            metric_regions_to_json(&j->metric));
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

static char *mesh_path(const struct sched_job *j, const char *what)
{
    char buf[4096];
    snprintf(buf, sizeof buf, "%s/meshes/job%" PRId64 "-%s.msh", j->s->state_dir, j->id, what);
    return xstrdup(buf);
}

/* Round robin among the jobs of the highest priority that have a candidate waiting and a free
 * worker of their adapter: the one dispatched least recently goes next. */
static struct sched_job *pick(struct sched *s, size_t *slot)
{
    struct sched_job *j, *best = NULL;
    size_t sl, best_slot = 0;
    for (j = s->jobs; j; j = j->next) {
        if (j->ad->inflight >= j->ad->workers || !job_has_waiting(j, &sl))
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

static void pump(struct sched *s)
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
            job_advance(j);
        while ((j = pick(s, &slot))) {
            struct slot *sl = slot == SLOT_DEFAULT ? &j->dflt : &j->slots[slot];
            char name[32];
            j->last_pick = ++s->clock;
            sl->state = SLOT_INFLIGHT;
            if (slot == SLOT_DEFAULT)
                snprintf(name, sizeof name, "default");
            else
                snprintf(name, sizeof name, "s%u-%zu", j->slots_generation, slot);
            if (dispatch(j, slot, sl->params, mesh_path(j, name)) != 0) {
                sl->state = SLOT_WAITING;
                break; /* out of memory or the pool refuses: try again on the next pump */
            }
        }
    } while (s->repump);
    s->pumping = 0;
    /* Finished jobs leave once nothing of theirs is in flight. */
    for (pp = &s->jobs; *pp;) {
        j = *pp;
        if (j->finished && j->inflight == 0) {
            *pp = j->next;
            job_free(j);
        } else {
            pp = &j->next;
        }
    }
}

static int transient(const struct pool_result *r)
{
    /* The worker process died or misbehaved under the request (killed from outside, a pool
     * restart, garbage): nothing says these parameters are at fault, so they are retried and
     * never cached. A failure the worker itself reports (the mesher's error, a crash of its
     * evaluation child, the worker's timeout) belongs to the parameters and is cached. */
    return r->status == POOL_FAILED && r->response == NULL;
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
        /* The final re-mesh of a best that came from the cache. */
        j->best_meshing = 0;
        if (r->status == POOL_OK) {
            free(j->best_mesh);
            j->best_mesh = ctx->out_path;
            ctx->out_path = NULL;
        }
    } else {
        struct slot *sl = ctx->slot == SLOT_DEFAULT ? &j->dflt
                          : ctx->slot < j->nslots   ? &j->slots[ctx->slot]
                                                    : NULL;
        struct store_eval_new e = {0};
        struct metric_stats st;
        int64_t id = -1;
        const char *reason = r->reason;
        int ok = r->status == POOL_OK, stale = !sl || sl->state != SLOT_INFLIGHT;

        if (ok && metric_stats_from_json(json_object_get(r->response, "stats"), &st, err,
                                         sizeof err) != 0) {
            ok = 0;
            reason = err;
        }
        if (sl && !transient(r)) {
            /* Committed the moment it arrives, also for a cancelled job or during shutdown:
             * it is good history, and a restarted job finds it instead of meshing again. */
            e.clone_key = sl->key;
            e.geometry_hash = j->hash;
            e.adapter = j->ad->name;
            e.mesher_version = j->ad->version;
            e.params = sl->params;
            e.status = ok ? STORE_EVAL_OK : STORE_EVAL_FAILED;
            e.reason = ok ? NULL : (reason ? reason : "failed");
            e.stats = ok ? &st : NULL;
            /* Unknown (NAN, stored as NULL) when the worker measured nothing, e.g. after a
             * timeout: 0 would read as "free". */
            e.mesh_ms = json_is_number(json_object_get(r->response, "mesh_ms"))
                            ? json_number_value(json_object_get(r->response, "mesh_ms"))
                            : NAN;
            e.score_ms = json_is_number(json_object_get(r->response, "score_ms"))
                             ? json_number_value(json_object_get(r->response, "score_ms"))
                             : NAN;
            e.first_job = j->id;
            if (store_eval_put(s->store, &e, &id, err, sizeof err) != 0)
                fprintf(stderr, "meshtuned: job %" PRId64 ": cannot store evaluation: %s\n",
                        j->id, err);
            else if (!stale)
                own_add(j, id);
        }
        if (s->closing || j->finished || stale) {
            /* Shutting down or cancelled: nothing is told; a restart asks again and finds
             * what was committed. */
        } else if (transient(r) && sl->retries < s->opt.max_retries) {
            sl->retries++;
            sl->state = SLOT_WAITING;
            fprintf(stderr, "meshtuned: job %" PRId64 ": %s; evaluation re-queued\n", j->id,
                    r->reason ? r->reason : "worker failed");
        } else if (ctx->slot == SLOT_DEFAULT) {
            default_record(j, id, ok ? &st : NULL,
                           json_number_value(json_object_get(r->response, "mesh_ms")),
                           ok ? NULL : (reason ? reason : "failed"), ok ? ctx->out_path : NULL);
            if (ok)
                ctx->out_path = NULL; /* default_record kept or removed it */
        } else {
            slot_tell(j, ctx->slot, id, ok ? &st : NULL, ok ? NULL : (reason ? reason : "failed"),
                      1, 0, ok ? ctx->out_path : NULL);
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
        if (s->inflight == 0) {
            sched_close_cb *c = s->close_cb;
            sched_free(s);
            if (c)
                c(NULL);
        }
        return;
    }
    pump(s);
}

/* ---- the end of a job ---- */

static int read_file(const char *path, char **buf, size_t *len)
{
    FILE *f = fopen(path, "rb");
    long n;
    if (!f)
        return -1;
    if (fseek(f, 0, SEEK_END) != 0 || (n = ftell(f)) < 0 || fseek(f, 0, SEEK_SET) != 0) {
        fclose(f);
        return -1;
    }
    *buf = malloc((size_t)n + 1);
    if (!*buf || fread(*buf, 1, (size_t)n, f) != (size_t)n) {
        free(*buf);
        fclose(f);
        return -1;
    }
    fclose(f);
    *len = (size_t)n;
    return 0;
}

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
    x = malloc(j->nvars * sizeof(double));
    if (!x || ga_best(j->ga, x, NULL) != 0) {
        free(x);
        return 0;
    }
    tmp.values = x;
    rc = slot_resolve(j, &tmp, err, sizeof err);
    free(x);
    if (rc != 0)
        return 0;
    rc = dispatch(j, SLOT_BEST, tmp.params, mesh_path(j, "best"));
    json_decref(tmp.params);
    if (rc != 0)
        return 0;
    j->best_meshing = 1;
    return 1;
}

static void job_finish(struct sched_job *j)
{
    const char *state = j->cancelled ? "cancelled" : j->best_eval >= 0 ? "done" : "failed";
    const char *why = j->cancelled ? "cancelled"
                      : j->study   ? "grid_complete"
                                   : ga_stop_name(ga_done(j->ga));
    char err[256];
    json_t *ev;

    if (!j->cancelled && remesh_best(j))
        return; /* finished when the mesh arrives */
    if (j->best_mesh) {
        char *buf;
        size_t len;
        if (read_file(j->best_mesh, &buf, &len) == 0) {
            store_job_set_best_mesh(j->s->store, j->id, buf, len, err, sizeof err);
            free(buf);
        }
    }
    checkpoint(j);
    {
        /* A job where nothing could be meshed says why (a geometry the mesher cannot load
         * fails every evaluation the same way). */
        char why_failed[320];
        snprintf(why_failed, sizeof why_failed, "every evaluation failed%s%s",
                 j->last_failure[0] ? "; the last: " : "", j->last_failure);
        store_job_set_state(j->s->store, j->id, state, why,
                            !strcmp(state, "failed") ? why_failed : NULL, err, sizeof err);
    }
    j->finished = 1;
    ev = json_pack("{s:I, s:s, s:s, s:o, s:o}", "job", (json_int_t)j->id, "state", state,
                   "stop_reason", why, "best_score",
                   isfinite(j->best_score) ? json_real(j->best_score) : json_null(),
                   "default_score",
                   isfinite(j->default_score) ? json_real(j->default_score) : json_null());
    emit(j, "job.done", ev);
    watch_free_all(j);
}
