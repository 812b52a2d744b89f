/* scheduler.c: jobs, their GAs, the clone cache and fair dispatch to the pool (scheduler.h).
 *
 * Life of a candidate: the GA asks for a generation; each new parameter set is resolved against
 * the adapter's space, keyed (clone_key.h) and looked up in the store. A hit is told at once (a
 * clone: no meshing); a miss waits for a free worker. Workers are shared by round robin among
 * the jobs of the highest priority that have work, so two jobs progress side by side. The tell
 * that completes a generation hands the breeding of the next one to libuv's thread pool
 * (sched_breed.c), and the GA state is checkpointed once it is bred.
 *
 * Crash safety rests on two facts: every evaluation is committed to the store the moment its
 * answer arrives, and a checkpoint is the GA state at a generation boundary. A restarted daemon
 * reloads the checkpoint, asks for the same generation again (same seed, same state), and finds
 * every candidate that was already evaluated in the store, so nothing committed is meshed twice
 * and the GA sees exactly the scores it would have seen.
 */
#include "scheduler.h"

#include <errno.h>
#include <fcntl.h>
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
#include "../util/sha256.h"
#include "../proto/jobspec.h"
#include "../proto/studyspec.h"
#include "../util/io.h"
#include "clone_key.h"
#include "sched_int.h"
#include "state_lock.h"

/* ---- small helpers ---- */

char *sched_strdup(const char *p)
{
    return p ? strdup(p) : NULL;
}

uint64_t sched_now_ms(const struct sched *s)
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
    /* Adapters may be added while jobs run (a registry reload): each job points into this
     * array, so it moves by hand and every job's pointer follows it. */
    na = malloc((s->nadapters + 1) * sizeof(*na));
    if (!na)
        return SCHED_ENOMEM;
    if (s->nadapters)
        memcpy(na, s->adapters, s->nadapters * sizeof(*na));
    for (struct sched_job *j = s->jobs; j; j = j->next)
        if (j->ad)
            j->ad = na + (j->ad - s->adapters);
    free(s->adapters);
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
    a->name = sched_strdup(name);
    a->version = sched_strdup(version);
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
        s->opt.max_retries = 3;
    s->state_dir = sched_strdup(opt->state_dir);
    s->opt.state_dir = s->state_dir;
    snprintf(dir, sizeof dir, "%s/geometries", s->state_dir);
    if ((rc = state_mkdir_p(dir)) == 0) {
        snprintf(dir, sizeof dir, "%s/meshes", s->state_dir);
        rc = state_mkdir_p(dir);
    }
    if (rc < 0) {
        snprintf(err, errlen, "cannot create %s: %s", dir, strerror(-rc));
        free(s->state_dir);
        free(s);
        return SCHED_EINVAL;
    }
    if ((rc = sched_fault_init(s)) < 0) {
        snprintf(err, errlen, "retry timer: %s", uv_strerror(rc));
        free(s->state_dir);
        free(s);
        return SCHED_ENOMEM;
    }
    *out = s;
    return 0;
}

void sched_watch_free_all(struct sched_job *j)
{
    while (j->watchers) {
        struct sched_watch *w = j->watchers;
        j->watchers = w->next;
        free(w);
    }
}

void sched_job_free(struct sched_job *j)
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
    free(j->fail_reason);
    free(j->project);
    free(j->geometry_path);
    sched_area_free(j->area);
    sched_watch_free_all(j);
    free(j);
}

void sched_free(struct sched *s)
{
    size_t i;
    while (s->jobs) {
        struct sched_job *j = s->jobs;
        s->jobs = j->next;
        sched_job_free(j);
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


void sched_close(struct sched *s, sched_close_cb *cb, void *data)
{
    struct sched_job *j;
    s->closing = 1;
    s->close_cb = cb;
    s->close_data = data;
    char err[512];
    /* A failure is logged; the job resumes from the checkpoint before. A generation loaded
     * with nothing left to tell (only clones, its job paused before asking on) is left to
     * the replay: the GA's state then is one its loader refuses. A job being bred is
     * checkpointed once bred, or, if its breed had not started, left to the replay too
     * (sched_breed.c). */
    for (j = s->jobs; j; j = j->next)
        if (!j->finished && j->ga && !j->breeding && (!j->nslots || sched_generation_open(j)))
            sched_checkpoint(j, err, sizeof err);
    sched_breed_close(s);
    if (s->inflight == 0)
        sched_fault_close(s); /* waits for the breeds */
}

/* ---- building a job from its spec ---- */

/* The file's extension is its format, one the adapter's describe listed (proto/jobspec.c took
 * no other): the mesher reads the file by it. A spec that names none, or not a plain word,
 * gets "dat". */
static const char *geometry_ext(const char *format)
{
    size_t n = format ? strlen(format) : 0;
    if (n < 1 || n > 16)
        return "dat";
    for (size_t i = 0; i < n; i++)
        if (!((format[i] >= 'a' && format[i] <= 'z') || (format[i] >= '0' && format[i] <= '9')))
            return "dat";
    return format;
}

/* Writes the geometry under state_dir/geometries/<hash>.<ext> (once: the name is its content)
 * and puts that path into `path`. */
static int geometry_file(struct sched *s, const char *hash, const char *fmt, const void *data,
                         size_t len, char *path, size_t pathlen, char *err, size_t errlen)
{
    char tmp[4200];
    struct stat st;
    int rc;

    snprintf(path, pathlen, "%s/geometries/%s.%s", s->state_dir, hash, geometry_ext(fmt));
    if (stat(path, &st) == 0 && (size_t)st.st_size == len)
        return 0;
    if (!data) {
        snprintf(err, errlen, "geometry %s is neither on disk nor given", hash);
        return SCHED_ESTORE;
    }
    /* Written aside and renamed: a worker never sees half a file. */
    snprintf(tmp, sizeof tmp, "%s.tmp%d", path, (int)getpid());
    rc = io_write_file(tmp, data, len, O_TRUNC, 0644);
    if (rc == 0 && rename(tmp, path) != 0)
        rc = -errno;
    if (rc == 0)
        return 0;
    unlink(tmp);
    snprintf(err, errlen, "cannot write %s: %s", path, strerror(-rc));
    return SCHED_ESTORE;
}

int sched_geometry_file(struct sched *s, const char *format, const void *data, size_t len,
                        char *path, size_t pathlen, char *err, size_t errlen)
{
    char hash[65];
    sha256_hex(data, len, hash);
    return geometry_file(s, hash, format, data, len, path, pathlen, err, errlen);
}

void sched_geometry_release(struct sched *s, const char *hash, const char *path)
{
    const struct sched_job *j;
    for (j = s->jobs; j; j = j->next)
        if (!strcmp(j->hash, hash))
            return;
    unlink(path);
}

/* The job's geometry file (geometry_file), its path recorded in the job. */
static int job_geometry_file(struct sched_job *j, const void *data, size_t len, char *err,
                             size_t errlen)
{
    const char *fmt = jobspec_geometry_file_format(json_object_get(j->spec, "geometry"));
    char path[4096];
    int rc = geometry_file(j->s, j->hash, fmt, data, len, path, sizeof path, err, errlen);
    j->geometry_path = sched_strdup(path);
    return rc;
}

int sched_job_geometry_restore(struct sched_job *j, char *err, size_t errlen)
{
    char *geo = NULL;
    size_t len = 0;
    int rc;
    if (store_geometry_get(j->s->store, j->hash, &geo, &len, NULL, err, errlen) != 0)
        return SCHED_ESTORE;
    free(j->geometry_path);
    j->geometry_path = NULL;
    rc = job_geometry_file(j, geo, len, err, errlen);
    free(geo);
    return rc;
}

/* Builds the in-memory job for `spec`. With `state` (a checkpoint) the GA resumes from it and
 * `history`, the entries the store keeps apart (empty for a checkpoint that holds its own);
 * otherwise a new GA is seeded with the mesher's defaults, then its warm starts and start
 * designs (sched_seed_designs). `unread`: resuming, and the store
 * could not be read for the geometry's bytes (they are stored: the job waits for them). */
static int job_build(struct sched *s, int64_t id, json_t *spec, const json_t *state,
                     const json_t *history, const void *geometry, size_t len, int unread,
                     struct sched_job **out, char *err, size_t errlen)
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
    j->project = sched_strdup(json_string_value(json_object_get(spec, "project")));
    if (!j->project)
        j->project = sched_strdup("default");
    j->priority = (int)json_integer_value(json_object_get(spec, "priority"));
    j->best_score = INFINITY;
    j->default_score = NAN;
    j->best_eval = j->default_eval = -1;
    j->started_ms = sched_now_ms(s);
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
    jobspec_sweep_metric(spec, &j->metric);
    if (jobspec_ga_space(spec, gv, JOBSPEC_MAX_VARIABLES, &j->nvars) != 0 || !j->nvars ||
        jobspec_ga_config(spec, &cfg) != 0) {
        snprintf(err, errlen, "variables: the job spec is not a normalized spec");
        rc = SCHED_EINVAL;
        goto fail;
    }
    if ((rc = job_geometry_file(j, geometry, len, err, errlen)) < 0) {
        /* Resuming with the bytes at hand (from the store) but no room for the workers' copy
         * (a full disk): an accident, not a reason to fail the job for good. It resumes
         * paused (sched_resume) and writes the file once there is room. A new job is refused
         * instead: its submitter hears why at once. */
        if (!(id > 0 && (geometry || unread) && j->geometry_path))
            goto fail;
        j->geometry_pending = 1;
    }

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
        j->ga = ga_from_json_history(state, history, err, errlen);
        if (!j->ga) {
            rc = SCHED_EINVAL;
            goto fail;
        }
        /* The store holds these entries already; a checkpoint with its history inline has
         * none apart, and the next checkpoint stores them all. */
        j->ckpt_history = json_array_size(history);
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
        j->fresh_ga = 1;
    }
    /* Generations are built on libuv's thread pool, not inside the tell (sched_breed.c). */
    if (j->ga)
        ga_defer_breeding(j->ga, 1);
    if (!state && (rc = sched_seed_designs(j, err, errlen)) != 0)
        goto fail;
    *out = j;
    return 0;
fail:
    sched_job_free(j);
    return rc;
}

/* The store set the job's history horizon when it created the row: read it back. A job whose
 * horizon cannot be read learns nothing rather than something another run would not. */
static void job_history_horizon(struct sched *s, struct sched_job *j)
{
    json_t *row = NULL;
    char err[256];
    if (store_job_summary(s->store, j->id, &row, err, sizeof err) == 0)
        j->history_before = json_integer_value(json_object_get(row, "history_before"));
    else
        fprintf(stderr, "meshtuned: job %" PRId64 ": no history: %s\n", j->id, err);
    json_decref(row);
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
        if (!j->finished && !j->parent && (!project || !strcmp(j->project, project)))
            n++;
    return n;
}

int sched_job_create(struct sched *s, json_t *spec, const void *geometry, size_t len,
                     int64_t parent, struct sched_job **out, char *err, size_t errlen)
{
    const char *project = json_string_value(json_object_get(spec, "project"));
    const char *format = jobspec_geometry_file_format(json_object_get(spec, "geometry"));
    struct sched_job *j;
    char hash[65];
    json_t *stored;
    int rc;

    if (s->closing) {
        snprintf(err, errlen, "the server is shutting down");
        return SCHED_ELIMIT;
    }
    /* An area job's areas are part of one job: the job counted, its areas are not. */
    if (!parent && active_jobs(s, NULL) >= s->opt.max_queued) {
        snprintf(err, errlen, "too many jobs: %zu are queued or running (limit %zu)",
                 active_jobs(s, NULL), s->opt.max_queued);
        return SCHED_ELIMIT;
    }
    if (!parent && active_jobs(s, project ? project : "default") >= s->opt.max_per_project) {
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
    if ((rc = job_build(s, 0, stored, NULL, NULL, geometry, len, 0, &j, err, errlen)) < 0) {
        json_decref(stored);
        return rc;
    }
    if (store_job_create(s->store, j->project, j->priority, stored, hash, j->ad->name, &j->id,
                         err, errlen) != 0) {
        json_decref(stored);
        sched_job_free(j);
        return SCHED_ESTORE;
    }
    json_decref(stored);
    job_history_horizon(s, j);
    j->parent = parent;
    *out = j;
    return 0;
}

void sched_job_link(struct sched *s, struct sched_job *j)
{
    job_link(s, j);
}

int sched_submit(struct sched *s, json_t *spec, const void *geometry, size_t len, int64_t *id,
                 char *err, size_t errlen)
{
    struct sched_job *j;
    int rc = sched_job_create(s, spec, geometry, len, 0, &j, err, errlen);
    if (rc != 0)
        return rc;
    *id = j->id;
    job_link(s, j);
    sched_pump(s);
    return 0;
}

/* A job that cannot resume is failed with the reason, logged; left "running" if even that
 * write fails: the next start tries again. */
static void resume_failed(struct sched *s, int64_t id, const char *why)
{
    char serr[256];
    fprintf(stderr, "meshtuned: job %" PRId64 " cannot resume: %s\n", id, why);
    if (store_job_set_state(s->store, id, "failed", NULL, why, serr, sizeof serr) != 0)
        fprintf(stderr, "meshtuned: job %" PRId64 ": cannot mark it failed: %s\n", id, serr);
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
        char gerr[512];
        int grc = hash ? store_geometry_get(s->store, hash, &geo, &glen, NULL, gerr, sizeof gerr)
                       : STORE_ENOTFOUND;
        /* A geometry that is not stored fails the job below (unless its file is still on
         * disk); one the store could not read now (a busy or failing disk) is waited for. */
        int unread = grc != 0 && grc != STORE_ENOTFOUND;
        if (unread)
            fprintf(stderr, "meshtuned: job %" PRId64 ": cannot read its geometry: %s\n", id,
                    gerr);
        const char *broken = json_string_value(json_object_get(row, "checkpoint_error"));
        if (broken) {
            /* Its checkpoint's history is not whole: a GA resumed from less would take
             * another course, so the job fails, naming why; the others resume. */
            snprintf(jerr, sizeof jerr, "its checkpoint cannot be read: %s", broken);
            free(geo);
            resume_failed(s, id, jerr);
            continue;
        }
        if (job_build(s, id, spec, json_is_object(cp) ? cp : NULL,
                      json_object_get(row, "checkpoint_history"), geo, glen, unread, &j, jerr,
                      sizeof jerr) != 0) {
            free(geo);
            resume_failed(s, id, jerr);
            continue;
        }
        free(geo);
        if (json_object_get(spec, "areas") && sched_area_resume(j, jerr, sizeof jerr) != 0) {
            resume_failed(s, id, jerr);
            sched_job_free(j);
            continue;
        }
        j->best_eval = json_is_integer(json_object_get(row, "best_eval"))
                           ? json_integer_value(json_object_get(row, "best_eval"))
                           : -1;
        if (json_is_number(json_object_get(row, "best_score")))
            j->best_score = json_number_value(json_object_get(row, "best_score"));
        if (json_is_integer(json_object_get(row, "default_eval")))
            j->default_eval = json_integer_value(json_object_get(row, "default_eval"));
        j->history_before = json_integer_value(json_object_get(row, "history_before"));
        j->observed = (size_t)json_integer_value(json_object_get(row, "observed"));
        j->capseen = json_array_size(evals) + 1;
        j->seen = calloc(j->capseen, sizeof(int64_t));
        if (!j->seen)
            j->capseen = 0;
        json_array_foreach(evals, k, e) {
            int64_t seq = json_integer_value(json_object_get(e, "seq"));
            int64_t eid = json_integer_value(json_object_get(e, "eval_id"));
            if (seq >= j->seq)
                j->seq = seq + 1;
            if (j->seen)
                j->seen[j->nseen++] = eid;
            if (!json_is_true(json_object_get(e, "clone")))
                sched_own_add(j, eid);
            /* The live counters go on from the rows (a replayed one writes none again). */
            sched_row_count(j, json_is_true(json_object_get(e, "clone")));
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
        if (j->geometry_pending && unread)
            sched_job_pause(j, "cannot read the job's geometry from the store", gerr);
        else if (j->geometry_pending)
            sched_job_pause(j, "cannot write the job's geometry file", jerr);
    }
    json_decref(jobs);
    (void)err;
    sched_pump(s);
    return 0;
}

int sched_cancel(struct sched *s, int64_t id, char *err, size_t errlen)
{
    struct sched_job *j;
    for (j = s->jobs; j; j = j->next)
        if (j->id == id && !j->finished) {
            j->cancelled = 1;
            sched_pump(s);
            return 0;
        }
    snprintf(err, errlen, "job %" PRId64 " is not queued or running", id);
    return SCHED_ENOTFOUND;
}

