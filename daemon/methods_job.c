/* methods_job.c: the methods on jobs as a whole — job.submit, job.cancel, and the summary and
 * progress job.get and job.list answer with (methods_int.h; those two answer from a cache in
 * methods_status.c); results and watches have families of their own. */
#include "methods_int.h"

#include <inttypes.h>
#include <math.h>
#include <time.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../util/sha256.h"
#include "../proto/jobspec_area.h"
#include "../proto/studyspec.h"
#include "config.h"
#include "scheduler.h"
#include "store.h"

/* The field a scheduler refusal names ("warm_start[1]: job 9 ..." -> "params.warm_start[1]"),
 * or NULL when the message does not start with one. */
static const char *submit_error_field(const char *err, char *field, size_t len)
{
    size_t n = strcspn(err, ": ");
    if (n == 0 || err[n] != ':' || n + 8 >= len)
        return NULL;
    snprintf(field, len, "params.%.*s", (int)n, err);
    return field;
}

/* A job.submit that waits for its geometry's load (methods_inspect): what it creates then. */
struct submit_call {
    struct methods_reply *reply;
    json_t *spec;
    unsigned char *bytes;
    size_t len;
};

static void submit_created(struct methods *m, struct submit_call *sc, struct rpc_error *e)
{
    char err[1024] = "", hash[65], field[RPC_FIELD_MAX];
    int64_t id;
    int rc;

    if (m->shutting_down || !m->sched) {
        rpc_error_set(e, RPC_SHUTTING_DOWN, NULL, "the server is shutting down");
        methods_reply_error(sc->reply, e);
        return;
    }
    rc = json_object_get(sc->spec, "areas")
             ? sched_submit_areas(m->sched, sc->spec, sc->bytes, sc->len, &id, err, sizeof err)
             : sched_submit(m->sched, sc->spec, sc->bytes, sc->len, &id, err, sizeof err);
    sha256_hex(sc->bytes, sc->len, hash);
    switch (rc) {
    case 0:
        methods_reply_result(sc->reply, json_pack("{s:I, s:s, s:s}", "job", (json_int_t)id,
                                                  "state", "queued", "geometry", hash));
        return;
    case SCHED_ELIMIT:
        if (m->shutting_down)
            rpc_error_set(e, RPC_SHUTTING_DOWN, NULL, "%s", err);
        /* sched_submit says which of its two limits was reached. */
        else if (!strncmp(err, "project", 7))
            rpc_error_limit(e, "params.project", "max_jobs_per_project",
                            (long long)m->cfg->limits.max_jobs_per_project, "%s", err);
        else
            rpc_error_limit(e, NULL, "max_queued_jobs",
                            (long long)m->cfg->limits.max_queued_jobs, "%s", err);
        break;
    case SCHED_EADAPTER:
        rpc_error_set(e, RPC_UNKNOWN_ADAPTER, "params.adapter", "params.%s", err);
        break;
    case SCHED_EINVAL:
        rpc_error_set(e, RPC_INVALID_PARAMS, submit_error_field(err, field, sizeof field),
                      "params.%s", err);
        break;
    default:
        rpc_error_set(e, RPC_INTERNAL_ERROR, NULL, "%s", err);
    }
    methods_reply_error(sc->reply, e);
}

/* The most elements metric.size may ask for over a geometry's bounding box, and how many
 * bounding box diagonals it may be: past either, every evaluation would time out or score
 * nothing, and the job would spend its budget on it (a typo, mm for m). */
#define SUBMIT_MAX_ELEMENTS 1e8
#define SUBMIT_MAX_SIZE_DIAGONALS 10.0

/* Refuses (-32602 on `field`) a target size `s` the loaded geometry (the worker's inspection,
 * borrowed) cannot take. Returns 0, or -1 with e set. */
static int size_fits(double s, const char *field, const json_t *inspection, struct rpc_error *e)
{
    const json_t *bbox = json_object_get(inspection, "bbox");
    double b[6], d[3], t, area, count, diag;
    int dim = (int)json_integer_value(json_object_get(inspection, "dimension"));
    char box[160];
    size_t i;

    if (!(s > 0) || json_array_size(bbox) != 6)
        return 0;
    for (i = 0; i < 6; i++)
        if (!json_is_number(json_array_get(bbox, i)) ||
            !isfinite(b[i] = json_number_value(json_array_get(bbox, i))))
            return 0;
    for (i = 0; i < 3; i++)
        d[i] = fabs(b[i + 3] - b[i]);
    /* d[0] >= d[1] >= d[2] */
    for (i = 0; i < 2; i++)
        for (size_t k = i + 1; k < 3; k++)
            if (d[k] > d[i])
                t = d[i], d[i] = d[k], d[k] = t;
    diag = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    snprintf(box, sizeof box, "[%g, %g, %g, %g, %g, %g]", b[0], b[1], b[2], b[3], b[4], b[5]);
    /* Nominal element count: a planar part's area over S^2 (its two largest extents); a
     * shell's or volume's surface area is at most the bounding box's, 2(dx dy + dy dz + dz dx). */
    area = dim <= 2 && d[2] <= 1e-9 * diag ? d[0] * d[1]
                                           : 2 * (d[0] * d[1] + d[1] * d[2] + d[2] * d[0]);
    count = area / (s * s);
    if (count > SUBMIT_MAX_ELEMENTS) {
        char many[32] = "more than 1e+300"; /* 1e-300 squared is no number */
        if (isfinite(count))
            snprintf(many, sizeof many, "about %.3g", count);
        return rpc_error_set(e, RPC_INVALID_PARAMS, field,
                             "%s: %g over the bounding box %s makes %s elements, more than the "
                             "limit of %g", field, s, box, many, SUBMIT_MAX_ELEMENTS);
    }
    if (diag > 0 && s > SUBMIT_MAX_SIZE_DIAGONALS * diag)
        return rpc_error_set(e, RPC_INVALID_PARAMS, field,
                             "%s: %g is larger than the limit of %g times the bounding box's "
                             "diagonal (%g, bounding box %s): no element can be that large (a "
                             "unit mistake?)", field, s, SUBMIT_MAX_SIZE_DIAGONALS, diag, box);
    return 0;
}

/* metric.size and an area job's areas.size (the size its curves are divided by) through
 * size_fits. Returns 0, or -1 with e set. */
static int submit_size_check(const json_t *spec, const json_t *inspection, struct rpc_error *e)
{
    const json_t *size = json_object_get(json_object_get(spec, "metric"), "size");
    const json_t *asize = json_object_get(json_object_get(spec, "areas"), "size");
    if (json_is_number(size) &&
        size_fits(json_number_value(size), "params.metric.size", inspection, e) < 0)
        return -1;
    if (json_is_number(asize) &&
        size_fits(json_number_value(asize), "params.areas.size", inspection, e) < 0)
        return -1;
    return 0;
}

static void on_submit_inspected(struct methods *m, void *data, const json_t *inspection,
                                const struct rpc_error *failed)
{
    struct submit_call *sc = data;
    struct rpc_error e;
    if (failed)
        methods_reply_error(sc->reply, failed);
    else if (inspection && submit_size_check(sc->spec, inspection, &e) < 0)
        methods_reply_error(sc->reply, &e);
    /* An area job's phase 1 needs the model as the mesher sees it (proto/jobspec_area.h). */
    else if (json_object_get(sc->spec, "areas") && jobspec_area_plan(sc->spec, inspection, &e) < 0)
        methods_reply_error(sc->reply, &e);
    else
        submit_created(m, sc, &e);
    json_decref(sc->spec);
    free(sc->bytes);
    free(sc);
}

/* Validates the spec, has the adapter's worker load the geometry (a geometry it cannot load
 * is refused here, -32005, not at the job's first evaluation), then creates the job. */
static int m_job_submit(struct methods *m, struct conn *c, const json_t *p,
                        struct methods_reply *reply, struct rpc_error *e)
{
    const char *const *dirs = (const char *const *)m->cfg->geometry_dirs;
    struct jobspec_limits lim = {m->cfg->limits.max_geometry, dirs, m->cfg->ngeometry_dirs};
    struct jobspec js;
    struct submit_call *sc;
    json_t *ads, *jp, *study, *jarea_params, *areas;
    int rc;
    (void)c;

    if (m->shutting_down)
        return rpc_error_set(e, RPC_SHUTTING_DOWN, NULL, "the server is shutting down");
    /* An area job is a job per surface (proto/jobspec_area.h); a design-space study is a job
     * whose variables are its two axes (proto/studyspec.h). */
    if (jobspec_area_split(p, &jarea_params, &areas, e) < 0)
        return -1;
    rc = studyspec_split(jarea_params, &jp, &study, e);
    json_decref(jarea_params);
    if (rc < 0) {
        json_decref(areas);
        return -1;
    }
    if (!(ads = methods_adapters_json(m))) {
        json_decref(jp);
        json_decref(study);
        json_decref(areas);
        return methods_oom(e);
    }
    rc = jobspec_validate(jp, ads, &lim, &js, e);
    json_decref(ads);
    json_decref(jp);
    if (rc < 0) {
        json_decref(study);
        json_decref(areas);
        return -1;
    }
    if (study && studyspec_attach(js.spec, study, e) < 0) {
        json_decref(areas);
        jobspec_free(&js);
        return -1;
    }
    if (areas && jobspec_area_attach(js.spec, areas, e) < 0) {
        jobspec_free(&js);
        return -1;
    }
    if (!(sc = calloc(1, sizeof(*sc)))) {
        jobspec_free(&js);
        return methods_oom(e);
    }
    /* The geometry's bytes, ours now: decoded inline content, or the file behind an allowed
     * path as jobspec read it when it checked it. */
    sc->reply = reply;
    sc->spec = json_incref(js.spec);
    sc->bytes = js.geometry;
    sc->len = js.geometry_len;
    js.geometry = NULL;
    jobspec_free(&js);
    methods_inspect(m, json_string_value(json_object_get(sc->spec, "adapter")),
                    jobspec_geometry_file_format(json_object_get(sc->spec, "geometry")),
                    sc->bytes, sc->len,
                    methods_geometry_name(json_object_get(p, "geometry"),
                                          json_object_get(sc->spec, "geometry")),
                    on_submit_inspected, sc);
    return 0;
}
/* Seconds between two of the store's times ("2025-01-31T12:00:00.123Z"); -1 when either is
 * missing or unreadable. */
static double seconds_between(const json_t *from, const json_t *to)
{
    struct tm a = {0}, b = {0};
    double fa = 0, fb = 0;
    const char *sa = json_string_value(from), *sb = json_string_value(to);
    if (!sa || !sb || sscanf(sa, "%4d-%2d-%2dT%2d:%2d:%2d%lf", &a.tm_year, &a.tm_mon, &a.tm_mday,
                             &a.tm_hour, &a.tm_min, &a.tm_sec, &fa) < 6 ||
        sscanf(sb, "%4d-%2d-%2dT%2d:%2d:%2d%lf", &b.tm_year, &b.tm_mon, &b.tm_mday, &b.tm_hour,
               &b.tm_min, &b.tm_sec, &fb) < 6)
        return -1;
    a.tm_year -= 1900, b.tm_year -= 1900, a.tm_mon -= 1, b.tm_mon -= 1;
    return difftime(timegm(&b), timegm(&a)) + (fb - fa);
}

/* job.get's progress (proto/PROTOCOL.md): the same fields whether the scheduler runs the job
 * (its live view, of which only these are public) or the store holds its last state. */
const struct methods_field methods_progress_fields[] = {
    {"generation", "generation"},   {"max_generations", "max_generations"},
    {"evaluations", "evaluations"}, {"meshes", "meshes"},
    {"max_iterations", "max_iterations"}, {"clones", "clones"},
    {"cached", "cached"},           {"failures", "failures"},
    {"best_score", "best_score"},   {"default_score", "default_score"},
    {"elapsed_s", "elapsed_s"},     {"observed", "observed"},
    {"inflight", "inflight"},       {"study_points", "study_points"},
    {NULL, NULL}};

/* Completes a progress object (stolen) that lacks max_generations, as a study's does (it has
 * no GA generations to bound), with null. Returns it, or NULL when out of memory. */
static json_t *progress_bounded(json_t *o)
{
    if (o && !json_object_get(o, "max_generations") &&
        json_object_set_new(o, "max_generations", json_null()) < 0) {
        json_decref(o);
        return NULL;
    }
    return o;
}

json_t *methods_progress_public(const json_t *live)
{
    json_t *o = json_object();
    if (o && methods_copy_fields(o, live, methods_progress_fields) < 0) {
        json_decref(o);
        return NULL;
    }
    return progress_bounded(o);
}

json_t *methods_job_progress(struct methods *m, int64_t id, const json_t *job)
{
    /* The store's trajectory counts: "clones" there are rows found in the store (cached), the
     * GA's own repeats are "ga_clones". */
    static const struct methods_field row_fields[] = {
        {"generation", "generation"},   {"evaluations", "evaluations"},
        {"meshes", "meshed"},           {"cached", "clones"},
        {"clones", "ga_clones"},        {"failures", "failures"},
        {"best_score", "best_score"},   {"default_score", "default_score"},
        {"observed", "observed"},       {NULL, NULL}};
    static const struct methods_field ga_fields[] = {
        {"max_generations", "max_generations"}, {"max_iterations", "max_iterations"}, {NULL, NULL}};
    json_t *live = sched_job_progress(m->sched, id), *o;
    double elapsed;
    if (live) {
        o = methods_progress_public(live);
        json_decref(live);
        return o;
    }
    o = json_object();
    elapsed = seconds_between(json_object_get(job, "started"), json_object_get(job, "finished"));
    if (o && (methods_copy_fields(o, job, row_fields) < 0 ||
              methods_copy_fields(o, json_object_get(json_object_get(job, "spec"), "ga"),
                                  ga_fields) < 0 ||
              json_object_set_new(o, "elapsed_s",
                                  elapsed >= 0 ? json_real(elapsed) : json_null()) < 0)) {
        json_decref(o);
        return NULL;
    }
    /* An area job meshes nothing itself: its counters are its areas'. */
    sched_area_stored_progress(m->store, json_object_get(job, "spec"), o);
    return progress_bounded(o);
}

json_t *methods_job_summary(struct methods *m, int64_t id, const json_t *job, int with_spec)
{
    static const struct methods_field fields[] = {
        {"project", "project"},     {"adapter", "adapter"},    {"state", "state"},       {"priority", "priority"},
        {"created_at", "created"},       {"updated_at", "updated"},
        {"started_at", "started"},       {"finished_at", "finished"},
        {"stop_reason", "stop_reason"}, {"error", "error"},      {"best_score", "best_score"},  {NULL, NULL}};
    json_t *o = json_object(), *live;
    if (!o || json_object_set_new(o, "job", json_integer((json_int_t)id)) < 0 ||
        methods_copy_fields(o, job, fields) < 0 ||
        json_object_set_new(o, "progress", methods_job_progress(m, id, job)) < 0 ||
        (with_spec && json_object_get(job, "spec") &&
         json_object_set(o, "spec", json_object_get(job, "spec")) < 0))
        goto oom;
    /* The store's state lags the live one by at most a generation: say what is true now. */
    live = sched_job_progress(m->sched, id);
    if (live) {
        /* A paused job (a failed write, e.g. a full disk) says why at the top. */
        static const struct methods_field live_fields[] = {
            {"state", "state"}, {"best_score", "best_score"}, {"paused_reason", "paused_reason"}, {NULL, NULL}};
        int rc = methods_copy_fields(o, live, live_fields);
        json_decref(live);
        if (rc < 0)
            goto oom;
    }
    return o;
oom:
    json_decref(o);
    return NULL;
}

static int m_job_cancel(struct methods *m, struct conn *c, const json_t *p, json_t **res,
                        struct rpc_error *e)
{
    static const char *const known[] = {"job", NULL};
    json_t *job;
    int64_t id;
    char err[256] = "";
    const char *state;
    (void)c;
    if (rpc_check_fields(p, "params", known, e) < 0 || methods_load_job(m, p, &id, &job, e) < 0)
        return -1;
    state = json_string_value(json_object_get(job, "state"));
    if (sched_cancel(m->sched, id, err, sizeof err) != 0 && strcmp(state ? state : "",
                                                                   "cancelled") != 0) {
        rpc_error_set(e, RPC_JOB_STATE, "params.job", "params.job: job %" PRId64 " is %s",
                      id, state ? state : "in an unknown state");
        json_decref(job);
        return -1;
    }
    json_decref(job);
    *res = json_pack("{s:I, s:s}", "job", (json_int_t)id, "state", "cancelled");
    return *res ? 0 : methods_oom(e);
}

const struct method methods_job_table[] = {
    {.name = "job.submit", .later = m_job_submit},
    {.name = "job.cancel", .fn = m_job_cancel},
    {.name = NULL},
};
