/* sched_area.c: area jobs (scheduler.h: sched_submit_areas) — one optimization per surface of
 * a model, the model delivered as one conforming mesh.
 *
 * An area job is a parent that meshes nothing itself. Phase 1 (proto/jobspec_area.h) fixed
 * the node count of every curve before the job exists; each area is then an ordinary job of
 * its own (spec "area": its surface and its boundary's counts), optimized by the GA on the
 * pool beside the others and beside every other job, its evaluations stored under a clone key
 * that includes the area (sched_eval.c), so a later job on the same model finds them. The
 * worker meshes an area alone with its curves fixed (adapter.h: restrict_area), so two areas
 * put the same nodes on the curve they share, and assembling is merging their best meshes
 * (mesh/mesh_merge.h): the delivered mesh is exactly the meshes that were scored. (A second
 * meshing of the whole model with per-surface options would not be: Gmsh 4.8.4 has per-surface
 * algorithm, recombination and smoothing, but MeshSizeFactor, RecombinationAlgorithm and the
 * curvature sizes are global options only.)
 *
 * With areas choosing their own curves' divisions (the plan's waves, jobspec_area.h), an area
 * of a later wave is "pending": it waits (sched_job_advance) until the areas that choose its
 * other curves are done, then area_release gives it the counts their best meshes have on those
 * curves, stores its spec so and lets it run: a shared curve is meshed by one area's choice
 * and reused exactly, so conformity still holds by construction.
 *
 * Not here: the plan (proto/jobspec_area.c), the areas' GA runs (the rest of the scheduler).
 */
#include "scheduler.h"

#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../mesh/mesh_merge.h"
#include "../mesh/metric_json.h"
#include "../mesh/msh.h"
#include "../proto/jobspec_area.h"
#include "sched_int.h"

struct sched_area {
    int64_t *jobs; /* each area's job, in spec.areas.list order */
    size_t n;
};

void sched_area_free(struct sched_area *a)
{
    if (!a)
        return;
    free(a->jobs);
    free(a);
}

/* The area state of parent j from its spec's "areas.jobs". 0 or -1 with err. */
static int area_attach(struct sched_job *j, char *err, size_t errlen)
{
    const json_t *ids = json_object_get(json_object_get(j->spec, "areas"), "jobs"), *v;
    size_t i;
    struct sched_area *a = calloc(1, sizeof(*a));
    if (!a || !(a->jobs = calloc(json_array_size(ids) + 1, sizeof *a->jobs))) {
        sched_area_free(a);
        snprintf(err, errlen, "out of memory");
        return -1;
    }
    json_array_foreach(ids, i, v)
        a->jobs[a->n++] = json_integer_value(v);
    if (a->n == 0 || a->n != jobspec_area_count(j->spec)) {
        sched_area_free(a);
        snprintf(err, errlen, "areas: the area job does not name one job per area");
        return -1;
    }
    j->area = a;
    return 0;
}

int sched_area_resume(struct sched_job *j, char *err, size_t errlen)
{
    return area_attach(j, err, errlen);
}

/* The earlier jobs area i of `spec` starts from (new reference): each warm_start entry as it
 * is, except an earlier area job, which stands for its area of the same name (or, unnamed, the
 * same surface) — the design iteration: the next variant of a model starts each area from what
 * worked for that area last time. An area the earlier model lacks starts from nothing of it. */
static json_t *area_warm_start(struct sched *s, const json_t *spec, size_t i)
{
    const json_t *given = json_object_get(json_object_get(spec, "areas"), "warm_start"), *v;
    const json_t *me = json_array_get(json_object_get(json_object_get(spec, "areas"), "list"), i);
    const char *name = json_string_value(json_object_get(me, "name"));
    json_t *out = json_array();
    size_t k;
    json_array_foreach(given, k, v) {
        json_t *row = NULL, *list, *a;
        char err[256];
        size_t m;
        if (store_job_summary(s->store, json_integer_value(v), &row, err, sizeof err) != 0 ||
            !json_object_get(json_object_get(row, "spec"), "areas")) {
            json_array_append(out, (json_t *)v); /* an ordinary job: as given */
            json_decref(row);
            continue;
        }
        list = json_object_get(json_object_get(json_object_get(row, "spec"), "areas"), "list");
        json_array_foreach(list, m, a) {
            const char *an = json_string_value(json_object_get(a, "name"));
            if (name && *name ? an && !strcmp(an, name)
                              : json_equal(json_object_get(a, "surface"),
                                           json_object_get(me, "surface"))) {
                json_array_append(out, json_array_get(json_object_get(json_object_get(
                                                          json_object_get(row, "spec"), "areas"),
                                                                      "jobs"), m));
                break;
            }
        }
        json_decref(row);
    }
    return out;
}

int sched_submit_areas(struct sched *s, json_t *spec, const void *geometry, size_t len,
                       int64_t *id, char *err, size_t errlen)
{
    size_t n = jobspec_area_count(spec), i, made = 0;
    struct sched_job *parent = NULL, **areas = calloc(n + 1, sizeof *areas);
    json_t *ids = json_array(), *pspec = NULL;
    int rc = SCHED_ENOMEM;

    if (!areas || !ids)
        goto fail_early;
    if (n == 0) {
        snprintf(err, errlen, "areas: the job has no areas");
        rc = SCHED_EINVAL;
        goto fail_early;
    }
    /* The job itself starts nothing: its warm starts are its areas' (area_warm_start). */
    json_t *ws = json_object_get(spec, "warm_start");
    if (!(pspec = json_deep_copy(spec)) ||
        json_object_set_new(json_object_get(pspec, "areas"), "warm_start",
                            ws ? json_incref(ws) : json_array()) != 0 ||
        json_object_set_new(pspec, "warm_start", json_array()) != 0)
        goto fail_early;
    /* The job and its areas exist together or not at all. */
    if (store_tx_begin(s->store, err, errlen) != 0) {
        rc = SCHED_ESTORE;
        goto fail_early;
    }
    rc = sched_job_create(s, pspec, geometry, len, 0, &parent, err, errlen);
    json_decref(pspec);
    pspec = NULL;
    if (rc != 0)
        goto fail;
    for (i = 0; i < n; i++, made++) {
        json_t *cspec = jobspec_area_child(parent->spec, i);
        if (cspec)
            json_object_set_new(cspec, "warm_start", area_warm_start(s, parent->spec, i));
        rc = cspec ? sched_job_create(s, cspec, geometry, len, parent->id, &areas[i], err,
                                      errlen)
                   : SCHED_ENOMEM;
        json_decref(cspec);
        if (rc != 0)
            goto fail;
        json_array_append_new(ids, json_integer((json_int_t)areas[i]->id));
    }
    rc = SCHED_ENOMEM;
    if (!(pspec = json_deep_copy(parent->spec)) ||
        json_object_set(json_object_get(pspec, "areas"), "jobs", ids) != 0)
        goto fail;
    json_decref(parent->spec);
    parent->spec = pspec;
    pspec = NULL;
    if (area_attach(parent, err, errlen) != 0)
        goto fail;
    if (store_job_set_spec(s->store, parent->id, parent->spec, err, errlen) != 0 ||
        store_tx_commit(s->store, err, errlen) != 0) {
        rc = SCHED_ESTORE;
        goto fail;
    }
    *id = parent->id;
    sched_job_link(s, parent);
    for (i = 0; i < n; i++)
        sched_job_link(s, areas[i]);
    json_decref(ids);
    free(areas);
    sched_pump(s);
    return 0;
fail:
    store_tx_rollback(s->store);
    for (i = 0; i < made; i++)
        sched_job_free(areas[i]);
    if (parent)
        sched_job_free(parent);
fail_early:
    json_decref(pspec);
    json_decref(ids);
    free(areas);
    if (rc == SCHED_ENOMEM)
        snprintf(err, errlen, "out of memory");
    return rc;
}

static struct sched_job *active_job(struct sched *s, int64_t id)
{
    struct sched_job *j;
    for (j = s->jobs; j; j = j->next)
        if (j->id == id)
            return j;
    return NULL;
}

void sched_area_forward(struct sched_job *child, const char *method, const json_t *event)
{
    struct sched_job *p = active_job(child->s, child->parent);
    const json_t *a = json_object_get(child->spec, "area");
    json_t *copy;
    if (!p || !p->watchers || p->finished ||
        (strcmp(method, "job.progress") != 0 && strcmp(method, "job.state") != 0))
        return;
    if (!(copy = json_deep_copy(event)))
        return;
    json_object_set_new(copy, "job", json_integer((json_int_t)p->id));
    json_object_set_new(copy, "area", json_pack("{s:I, s:O, s:O}", "job",
                                                (json_int_t)child->id, "surface",
                                                json_object_get(a, "surface"), "name",
                                                json_object_get(a, "name")));
    sched_emit(p, method, copy);
}

/* Area i's name for messages: its physical name, or its surface tag. */
static void area_label(const json_t *spec, size_t i, char *buf, size_t len)
{
    const json_t *a = json_array_get(json_object_get(json_object_get(spec, "areas"), "list"), i);
    const char *name = json_string_value(json_object_get(a, "name"));
    int surface = (int)json_integer_value(json_object_get(a, "surface"));
    if (name && *name)
        snprintf(buf, len, "area %s (surface %d)", name, surface);
    else
        snprintf(buf, len, "area surface %d", surface);
}

/* The tolerance two areas' copies of a node agree within: far below any element, far above
 * the rounding of the same curve point computed twice. */
static double merge_tolerance(const struct mesh *parts, size_t n)
{
    double big = 1;
    for (size_t i = 0; i < n; i++)
        for (size_t k = 0; k < 3 * parts[i].nnodes; k++)
            if (fabs(parts[i].xyz[k]) > big)
                big = fabs(parts[i].xyz[k]);
    return 1e-9 * big;
}

/* Merges the areas' best meshes into *whole (initialised by the caller). 0, or -1 with err. */
static int area_assemble(struct store *st, const struct sched_area *a, struct mesh *whole,
                         double *tol, char *err, size_t errlen)
{
    struct mesh *parts = calloc(a->n + 1, sizeof *parts);
    size_t i, nread = 0;
    int rc = -1;
    if (!parts) {
        snprintf(err, errlen, "out of memory");
        return -1;
    }
    for (i = 0; i < a->n; i++, nread++) {
        char *msh = NULL, merr[256];
        size_t len = 0;
        mesh_init(&parts[i]);
        if (store_job_best_mesh(st, a->jobs[i], &msh, &len, merr, sizeof merr) != 0 ||
            msh_read_buffer(msh, len, "area mesh", &parts[i], merr, sizeof merr) != 0) {
            free(msh);
            snprintf(err, errlen, "the best mesh of the area job %" PRId64 ": %s", a->jobs[i],
                     merr);
            nread++;
            goto out;
        }
        free(msh);
    }
    *tol = merge_tolerance(parts, a->n);
    for (i = 0; i < a->n; i++)
        if (mesh_merge(whole, &parts[i], *tol) != 0) {
            snprintf(err, errlen, "out of memory merging the areas' meshes");
            goto out;
        }
    rc = 0;
out:
    for (i = 0; i < nread; i++)
        mesh_free(&parts[i]);
    free(parts);
    return rc;
}

/* Commits the end of area job j (every area's job has ended): the assembled mesh, the model's
 * total (the area-weighted mean of the areas' best scores), the state; then "job.done". */
static void area_finish(struct sched_job *j)
{
    struct sched *s = j->s;
    const struct sched_area *a = j->area;
    char err[512] = "", error[1024] = "", label[160];
    const char *state = j->fail_reason ? "failed" : j->cancelled ? "cancelled" : "done";
    struct mesh whole;
    size_t i;
    json_t *ev;

    mesh_init(&whole);
    if (j->fail_reason)
        snprintf(error, sizeof error, "%s", j->fail_reason);
    for (i = 0; i < a->n && !strcmp(state, "done"); i++) {
        json_t *row = NULL;
        const char *cs;
        if (store_job_summary(s->store, a->jobs[i], &row, err, sizeof err) != 0) {
            sched_job_pause(j, "cannot read an area's job", err);
            goto out;
        }
        cs = json_string_value(json_object_get(row, "state")) ?: "";
        area_label(j->spec, i, label, sizeof label);
        if (!strcmp(cs, "cancelled")) {
            state = "cancelled";
        } else if (strcmp(cs, "done") != 0) {
            state = "failed";
            snprintf(error, sizeof error, "%s, job %" PRId64 ", %s: %s", label, a->jobs[i], cs,
                     json_string_value(json_object_get(row, "error")) ?: "no result");
        }
        json_decref(row);
    }
    if (!strcmp(state, "done")) {
        char *msh = NULL;
        size_t len = 0;
        double tol = 0;
        struct mesh_conformity c;
        if (area_assemble(s->store, a, &whole, &tol, err, sizeof err) != 0) {
            state = "failed";
            snprintf(error, sizeof error, "assembling the model: %s", err);
        } else if (msh_write_buffer(&whole, 0, &msh, &len, err, sizeof err) != 0 ||
                   store_job_set_best_mesh(s->store, j->id, msh, len, err, sizeof err) != 0) {
            free(msh);
            sched_job_pause(j, "cannot store the assembled mesh", err);
            goto out;
        } else {
            free(msh);
            if (mesh_conformity_check(&whole, tol, &c) == 0)
                fprintf(stderr, "meshtuned: job %" PRId64 ": %zu areas assembled: %zu nodes, "
                        "%zu elements, %zu duplicate nodes, %zu open edges on shared curves, "
                        "%zu edges of three elements\n", j->id, a->n, c.nodes, c.elements,
                        c.duplicate_nodes, c.open_shared, c.edges_over_two);
        }
        /* the model's total as job.result's table weighs it: one definition */
        json_t *row = json_pack("{s:O, s:s}", "spec", j->spec, "state", "running");
        json_t *table = row ? sched_area_table(s->store, row) : NULL;
        if (!strcmp(state, "done") && json_is_number(json_object_get(table, "total")))
            j->best_score = json_number_value(json_object_get(table, "total"));
        json_decref(table);
        json_decref(row);
    }
    if (sched_checkpoint(j, err, sizeof err) != 0) {
        sched_job_pause(j, "cannot checkpoint the job", err);
        goto out;
    }
    if (store_job_set_state(s->store, j->id, state,
                            !strcmp(state, "done") ? "areas_assembled"
                            : !strcmp(state, "cancelled") ? "cancelled" : "area_failed",
                            error[0] ? error : NULL, err, sizeof err) != 0) {
        sched_job_pause(j, "cannot record the job's end", err);
        goto out;
    }
    j->finished = 1;
    ev = json_pack("{s:I, s:s, s:s, s:o, s:n}", "job", (json_int_t)j->id, "state", state,
                   "stop_reason", !strcmp(state, "done") ? "areas_assembled"
                                  : !strcmp(state, "cancelled") ? "cancelled" : "area_failed",
                   "best_score", isfinite(j->best_score) ? json_real(j->best_score)
                                                         : json_null(),
                   "default_score");
    if (ev && error[0])
        json_object_set_new(ev, "error", json_string(error));
    sched_emit(j, "job.done", ev);
    sched_watch_free_all(j);
out:
    mesh_free(&whole);
}

/* The nodes the stored best mesh of job `id` has on curve `tag` (its line elements + 1), 0
 * when it has none, -1 with err when it cannot be read. */
static long best_mesh_curve_nodes(struct store *st, int64_t id, int tag, char *err,
                                  size_t errlen)
{
    char *msh = NULL;
    size_t len = 0;
    struct mesh m;
    long n = 0;
    mesh_init(&m);
    if (store_job_best_mesh(st, id, &msh, &len, err, errlen) != 0 ||
        msh_read_buffer(msh, len, "area mesh", &m, err, errlen) != 0) {
        free(msh);
        mesh_free(&m);
        return -1;
    }
    for (size_t i = 0; i < m.nothers; i++)
        n += m.others[i].dim == 1 && m.others[i].entity == tag;
    free(msh);
    mesh_free(&m);
    return n ? n + 1 : 0;
}

/* The area of parent spec that chooses curve `tag` (its "free" has it, or, with classes, one
 * of its "classes": then *cls is that class), or -1. */
static long chooser_of(const json_t *spec, int tag, const json_t **cls)
{
    const json_t *list = json_object_get(json_object_get(spec, "areas"), "list"), *a, *t, *c;
    size_t i, k, m;
    *cls = NULL;
    json_array_foreach(list, i, a) {
        json_array_foreach(json_object_get(a, "classes"), m, c)
            json_array_foreach(json_object_get(c, "curves"), k, t)
                if (json_integer_value(t) == tag) {
                    *cls = c;
                    return (long)i;
                }
        json_array_foreach(json_object_get(a, "free"), k, t)
            if (json_integer_value(t) == tag)
                return (long)i;
    }
    return -1;
}

/* The count job `id`'s best mesh chose for curve `tag`: its own nodes on it, or, for a curve
 * of class `cls` it does not bound, those on a curve of that class it does (one count per
 * class, jobspec_area.h). 0 when none, -1 with err. */
static long chosen_nodes(struct store *st, int64_t id, int tag, const json_t *cls, char *err,
                         size_t errlen)
{
    long n = best_mesh_curve_nodes(st, id, tag, err, errlen);
    size_t k;
    const json_t *t;
    json_array_foreach(json_object_get(cls, "curves"), k, t)
        if (n == 0)
            n = best_mesh_curve_nodes(st, id, (int)json_integer_value(t), err, errlen);
    return n;
}

/* Area c of parent j waits for the curves earlier waves choose (jobspec_area.h): once every
 * area that chooses one of them is done, c's boundary takes the counts those areas' best
 * meshes have on them, c's spec is stored so, and c runs. An area whose chooser did not end
 * done is cancelled (the area job fails or is cancelled anyway). 1 released, 0 waits, -1 on
 * a store error (j paused). */
static int area_release(struct sched_job *j, struct sched_job *c)
{
    json_t *spec = json_deep_copy(c->spec), *curves, *e;
    json_t *area = json_object_get(spec, "area");
    char err[512];
    size_t i;
    int rc = 0;
    if (!spec)
        return 0;
    curves = json_object_get(area, "curves");
    json_array_foreach(curves, i, e) {
        int tag = (int)json_integer_value(json_array_get(e, 0));
        const json_t *cls;
        long k = chooser_of(j->spec, tag, &cls), nodes;
        int64_t id;
        json_t *row = NULL;
        const char *st;
        if (k < 0 || (id = j->area->jobs[k]) == c->id)
            continue; /* the plan's, the user's, or its own */
        if (store_job_summary(j->s->store, id, &row, err, sizeof err) != 0) {
            sched_job_pause(j, "cannot read an area's job", err);
            rc = -1;
            goto out;
        }
        st = json_string_value(json_object_get(row, "state")) ?: "";
        if (strcmp(st, "done") != 0) {
            if (!strcmp(st, "failed") || !strcmp(st, "cancelled")) {
                c->cancelled = 1;
                j->s->repump = 1;
            }
            json_decref(row);
            goto out;
        }
        json_decref(row);
        nodes = chosen_nodes(j->s->store, id, tag, cls, err, sizeof err);
        if (nodes < 0) {
            sched_job_pause(j, "cannot read an area's best mesh", err);
            rc = -1;
            goto out;
        }
        if (nodes < 2) {
            /* without its count the two areas would not agree: the model fails, says why */
            char msg[256];
            snprintf(msg, sizeof msg, "areas: the best mesh of the area job %" PRId64 " has "
                     "no line elements on curve %d, which the area job %" PRId64 " shares",
                     id, tag, c->id);
            sched_job_fail(j, "failed", msg);
            goto out;
        }
        json_array_set_new(e, 1, json_integer(nodes));
    }
    json_object_del(area, "pending");
    if (store_job_set_spec(j->s->store, c->id, spec, err, sizeof err) != 0) {
        sched_job_pause(j, "cannot store an area's boundary", err);
        rc = -1;
        goto out;
    }
    json_decref(c->spec);
    c->spec = spec;
    spec = NULL;
    /* an identical earlier area's horizon (store_job_set_spec), which it learns from */
    json_t *row = NULL;
    if (store_job_summary(j->s->store, c->id, &row, err, sizeof err) != 0) {
        sched_job_pause(j, "cannot read an area's job", err);
        rc = -1;
        goto out;
    }
    c->history_before = json_integer_value(json_object_get(row, "history_before"));
    json_decref(row);
    j->s->repump = 1;
    rc = 1;
out:
    json_decref(spec);
    return rc;
}

void sched_area_advance(struct sched_job *j)
{
    struct sched_area *a = j->area;
    size_t i, open = 0;
    if (j->finished || j->paused || !a)
        return;
    for (i = 0; i < a->n; i++) {
        struct sched_job *c = active_job(j->s, a->jobs[i]);
        if (!c || c->finished)
            continue;
        c->parent = j->id; /* a resumed area learns its job here */
        if (jobspec_area_pending(c->spec) && !c->cancelled && area_release(j, c) < 0)
            return; /* paused */
        /* running once its first area runs */
        if (c->started && sched_job_mark_running(j) != 0)
            return; /* paused */
        if ((j->cancelled || j->fail_reason) && !c->cancelled) {
            c->cancelled = 1;
            j->s->repump = 1;
        }
        open++;
    }
    if (open == 0)
        area_finish(j);
}

/* The counters of job.progress an area job sums over its areas. */
struct area_counts {
    json_int_t ev, meshes, cached, clones, failures;
};

/* Adds area job `id`'s stored counters (a store error adds nothing: the sum is for a status
 * line, and the areas' own rows stay readable one by one). */
static void add_stored_counts(struct store *st, int64_t id, struct area_counts *n)
{
    json_t *row = NULL;
    char err[256];
    if (store_job_summary(st, id, &row, err, sizeof err) != 0)
        return;
    n->ev += json_integer_value(json_object_get(row, "evaluations"));
    n->meshes += json_integer_value(json_object_get(row, "meshed"));
    n->cached += json_integer_value(json_object_get(row, "clones"));
    n->clones += json_integer_value(json_object_get(row, "ga_clones"));
    n->failures += json_integer_value(json_object_get(row, "failures"));
    json_decref(row);
}

static void put_counts(json_t *o, const struct area_counts *n, json_int_t max)
{
    json_object_set_new(o, "evaluations", json_integer(n->ev));
    json_object_set_new(o, "meshes", json_integer(n->meshes));
    json_object_set_new(o, "cached", json_integer(n->cached));
    json_object_set_new(o, "clones", json_integer(n->clones));
    json_object_set_new(o, "failures", json_integer(n->failures));
    json_object_set_new(o, "max_iterations", json_integer(max));
}

void sched_area_progress(const struct sched_job *j, json_t *o)
{
    const struct sched_area *a = j->area;
    struct area_counts n = {0};
    json_int_t max = 0;
    for (size_t i = 0; a && i < a->n; i++) {
        const struct sched_job *c = active_job(j->s, a->jobs[i]);
        max += json_integer_value(json_object_get(json_object_get(j->spec, "ga"),
                                                  "max_iterations"));
        if (c && !c->finished) {
            struct ga_stats gs;
            sched_job_stats(c, &gs);
            n.ev += c->seq, n.meshes += (json_int_t)c->meshed, n.cached += (json_int_t)c->cached;
            n.clones += (json_int_t)gs.clones, n.failures += (json_int_t)gs.failures;
        } else {
            add_stored_counts(j->s->store, a->jobs[i], &n);
        }
    }
    put_counts(o, &n, max);
}

int sched_area_stored_progress(struct store *st, const json_t *spec, json_t *o)
{
    const json_t *ids = json_object_get(json_object_get(spec, "areas"), "jobs"), *v;
    json_int_t per = json_integer_value(json_object_get(json_object_get(spec, "ga"),
                                                        "max_iterations"));
    struct area_counts n = {0};
    size_t i;
    if (!json_is_array(ids))
        return 0;
    json_array_foreach(ids, i, v)
        add_stored_counts(st, (int64_t)json_integer_value(v), &n);
    put_counts(o, &n, per * (json_int_t)json_array_size(ids));
    return 1;
}

json_t *sched_area_table(struct store *st, const json_t *row)
{
    const json_t *spec = json_object_get(row, "spec");
    const json_t *list = json_object_get(json_object_get(spec, "areas"), "list");
    const json_t *ids = json_object_get(json_object_get(spec, "areas"), "jobs"), *item;
    struct metric_settings ms;
    json_t *out, *areas = json_array(), *conf = json_null();
    double wsum = 0, dsum = 0, asum = 0, dasum = 0;
    char err[256];
    size_t i;

    if (!json_object_get(spec, "areas") || !areas) {
        json_decref(areas);
        return NULL;
    }
    metric_settings_default(&ms);
    metric_settings_from_json(json_object_get(spec, "metric"), &ms, err, sizeof err);
    json_array_foreach(list, i, item) {
        int64_t cid = json_integer_value(json_array_get(ids, i));
        json_t *crow = NULL, *r, *best = json_null(), *params = json_null();
        struct store_eval ev = {0};
        double area = NAN;
        r = json_pack("{s:O, s:O, s:I}", "surface", json_object_get(item, "surface"), "name",
                      json_object_get(item, "name"), "job", (json_int_t)cid);
        if (!r || json_array_append_new(areas, r) != 0)
            break;
        if (cid <= 0 || store_job_summary(st, cid, &crow, err, sizeof err) != 0) {
            json_object_set_new(r, "state", json_null());
            continue;
        }
        json_object_set(r, "state", json_object_get(crow, "state"));
        json_object_set(r, "score", json_object_get(crow, "best_score"));
        json_object_set(r, "default_score", json_object_get(crow, "default_score"));
        int64_t be = json_integer_value(json_object_get(crow, "best_eval"));
        if (be > 0 && store_eval_get(st, be, &ev, err, sizeof err) == 0 &&
            ev.status == STORE_EVAL_OK) {
            struct metric_score sc;
            metric_score(&ev.stats, &ms, &sc);
            best = metric_report_to_json(&ev.stats, &sc);
            params = json_incref(ev.params);
            area = ev.stats.area;
        }
        json_object_set_new(r, "params", params);
        json_object_set_new(r, "breakdown", best);
        json_object_set_new(r, "area", isfinite(area) ? json_real(area) : json_null());
        if (isfinite(area) && json_is_number(json_object_get(crow, "best_score"))) {
            wsum += area * json_number_value(json_object_get(crow, "best_score"));
            asum += area;
        }
        if (isfinite(area) && json_is_number(json_object_get(crow, "default_score"))) {
            dsum += area * json_number_value(json_object_get(crow, "default_score"));
            dasum += area;
        }
        store_eval_clear(&ev);
        json_decref(crow);
    }
    /* The assembled mesh's conformity, measured on what the store holds. */
    if (!strcmp(json_string_value(json_object_get(row, "state")) ?: "", "done")) {
        char *msh = NULL;
        size_t len = 0;
        struct mesh m;
        struct mesh_conformity c;
        mesh_init(&m);
        if (store_job_best_mesh(st, json_integer_value(json_object_get(row, "id")), &msh,
                                &len, err, sizeof err) == 0 &&
            msh_read_buffer(msh, len, "assembled mesh", &m, err, sizeof err) == 0 &&
            mesh_conformity_check(&m, merge_tolerance(&m, 1), &c) == 0)
            conf = json_pack("{s:I, s:I, s:I, s:I, s:I, s:I, s:I, s:I}", "nodes",
                             (json_int_t)c.nodes, "elements", (json_int_t)c.elements,
                             "duplicate_nodes", (json_int_t)c.duplicate_nodes, "edges",
                             (json_int_t)c.edges, "edges_over_two", (json_int_t)c.edges_over_two,
                             "open_edges", (json_int_t)c.open_edges, "open_shared",
                             (json_int_t)c.open_shared, "open_off_curves",
                             (json_int_t)c.open_off_curves);
        free(msh);
        mesh_free(&m);
    }
    out = json_pack("{s:o, s:o, s:o, s:s, s:o}", "areas", areas, "total",
                    asum > 0 ? json_real(wsum / asum) : json_null(), "default_total",
                    dasum > 0 ? json_real(dsum / dasum) : json_null(), "weighting", "area",
                    "conformity", conf ? conf : json_null());
    return out;
}
