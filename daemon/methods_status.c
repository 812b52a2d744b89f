/* methods_status.c: job.get and job.list (methods_int.h), answered from a cache of serialized
 * summaries; what a summary holds is methods_job.c's (methods_job_summary), what the
 * scheduler tells of a running job sched_progress.c's.
 *
 * Status is asked for far more often than a job changes (a watcher's CLI, dashboards), so
 * job.get does not read the store and re-serialize the spec per request. Each job's summary
 * is kept serialized, the store's part of it ("head", an object without its closing brace),
 * together with the live progress it was made under ("key": the scheduler's progress, NULL for
 * a job the scheduler no longer runs). A request compares the live progress now with the key,
 * all but its clock fields: equal, and only the live part (state, best_score, paused_reason,
 * progress) is written and appended, field by field into the answer, with no JSON objects
 * built; different (the job changed: an evaluation, a generation, a pause, its end), and the
 * head is made again from the store. A job that has ended changes no more and is answered from
 * its head alone. One slot per job id modulo SUMMARY_SLOTS: a busy daemon keeps the jobs asked
 * about lately.
 *
 * job.list keeps its last answer's heads the same way, for one set of params, made under a
 * count of the store's writes (store_changes): while no row changed and every listed job is
 * still live or not as it was, the list is the same, and each request only appends the live
 * parts.
 *
 * The live part itself is kept as text too ("tail"), made under the scheduler's plain view of
 * the job (sched_job_live), with its two clock fields cut out: while the view is the same but
 * for the clock, a request neither builds the progress object nor compares it, and writes the
 * tail's pieces with the clock's two numbers between them. */
#include "methods_int.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "scheduler.h"
#include "store.h"

#define SUMMARY_SLOTS 64

/* A live part as text without the values of progress.elapsed_s and progress.inflight: they go
 * at offsets cut[0] and cut[1]. text NULL: none kept. */
struct live_text {
    struct sched_live view; /* what it was made under */
    char *text;
    size_t len, cut[2];
};

struct summary_slot {
    int64_t id; /* 0: empty */
    json_t *key;
    char *head;
    size_t len;
    struct live_text tail;
};

struct list_row {
    int64_t id;
    int live; /* its head lacks the live part */
    char *head;
    size_t len;
    struct live_text tail;
};

struct methods_cache {
    struct summary_slot slots[SUMMARY_SLOTS];
    /* The clock values written last, and their text (elapsed_s changes once per loop
     * iteration, not per request). */
    json_t *clock_real, *clock_int;
    double elapsed;
    int64_t inflight;
    char elapsed_text[40], inflight_text[24];
    size_t elapsed_len, inflight_len;
    /* job.list's last answer: params, the store's write count then, its rows */
    int list_valid;
    char *list_project;
    int list_state;
    json_int_t list_limit;
    uint64_t list_changes;
    struct list_row *rows;
    size_t nrows;
};

static void live_text_clear(struct live_text *lt)
{
    free(lt->text);
    lt->text = NULL;
}

static void list_rows_free(struct methods_cache *cache)
{
    for (size_t i = 0; i < cache->nrows; i++) {
        free(cache->rows[i].head);
        live_text_clear(&cache->rows[i].tail);
    }
    free(cache->rows);
    free(cache->list_project);
    cache->rows = NULL;
    cache->list_project = NULL;
    cache->nrows = 0;
    cache->list_valid = 0;
}

void methods_job_cache_free(struct methods_cache *cache)
{
    size_t i;
    if (!cache)
        return;
    for (i = 0; i < SUMMARY_SLOTS; i++) {
        json_decref(cache->slots[i].key);
        free(cache->slots[i].head);
        live_text_clear(&cache->slots[i].tail);
    }
    list_rows_free(cache);
    json_decref(cache->clock_real);
    json_decref(cache->clock_int);
    free(cache);
}

static struct methods_cache *job_cache(struct methods *m)
{
    struct methods_cache *cache = m->cache;
    if (cache)
        return cache;
    if (!(cache = calloc(1, sizeof(*cache))))
        return NULL;
    /* Set to each clock value in turn and serialized as the progress object's are. */
    cache->clock_real = json_real(0);
    cache->clock_int = json_integer(0);
    if (!cache->clock_real || !cache->clock_int) {
        methods_job_cache_free(cache);
        return NULL;
    }
    cache->elapsed_len = cache->inflight_len = 0;
    return m->cache = cache;
}

/* What in a live progress object changes by itself: the clock, evaluations in flight. */
static int is_clock_field(const char *k)
{
    return !strcmp(k, "elapsed_s") || !strcmp(k, "inflight");
}

static size_t fields_but_clock(const json_t *o)
{
    return json_object_size(o) - (json_object_get(o, "elapsed_s") != NULL) -
           (json_object_get(o, "inflight") != NULL);
}

/* Whether two live progress objects (or NULLs: a job the scheduler does not run) differ in
 * more than their clock fields. */
static int live_changed(const json_t *now, const json_t *then)
{
    const char *k;
    json_t *v;
    if (!now || !then)
        return now != then;
    if (fields_but_clock(now) != fields_but_clock(then))
        return 1;
    json_object_foreach((json_t *)now, k, v) {
        const json_t *w;
        if (!is_clock_field(k) && (!(w = json_object_get(then, k)) || !json_equal(v, (json_t *)w)))
            return 1;
    }
    return 0;
}


/* Appends "to":value for each of `fields` that `src` has, each after a comma. */
static int text_fields(struct buf *out, const json_t *src, const struct methods_field *fields,
                       int *first)
{
    for (; fields->to; fields++) {
        const json_t *v = json_object_get(src, fields->from);
        if (!v)
            continue;
        if ((!*first && buf_puts(out, ",") < 0) || buf_puts(out, "\"") < 0 ||
            buf_puts(out, fields->to) < 0 || buf_puts(out, "\":") < 0 || rpc_buf_json(out, v) < 0)
            return -1;
        *first = 0;
    }
    return 0;
}

/* Whether progress field `name` is one of the clock's (cut out of a kept tail): its index in
 * live_text.cut, or -1. */
static int clock_cut(const char *name)
{
    return !strcmp(name, "elapsed_s") ? 0 : !strcmp(name, "inflight") ? 1 : -1;
}

/* ,"state":...,"best_score":...[,"paused_reason":...],"progress":{...}} — the live part of a
 * summary, with the object's closing brace: what methods_job_summary takes from the scheduler
 * (progress as methods_progress_public makes it). With `cut` (a tail to keep), the clock
 * fields' values are left out and where they go is stored in cut[] (offsets from the start of
 * what this call appends); it returns 1 then when the object lacks one of them. */
static int live_tail(struct buf *out, const json_t *live, size_t cut[2])
{
    static const struct methods_field live_fields[] = {
        {"state", "state"}, {"best_score", "best_score"}, {"paused_reason", "paused_reason"},
        {NULL, NULL}};
    const struct methods_field *f;
    size_t start = out->len;
    int first = 0, pfirst = 1, ncut = 0;
    if (text_fields(out, live, live_fields, &first) < 0 || buf_puts(out, ",\"progress\":{") < 0)
        return -1;
    for (f = methods_progress_fields; f->to; f++) {
        const json_t *v = json_object_get(live, f->from);
        int k = cut ? clock_cut(f->to) : -1;
        if (!v)
            continue;
        if ((!pfirst && buf_puts(out, ",") < 0) || buf_puts(out, "\"") < 0 ||
            buf_puts(out, f->to) < 0 || buf_puts(out, "\":") < 0)
            return -1;
        pfirst = 0;
        if (k >= 0) {
            cut[k] = out->len - start;
            ncut++;
        } else if (rpc_buf_json(out, v) < 0) {
            return -1;
        }
    }
    if (!json_object_get(live, "max_generations") &&
        buf_puts(out, pfirst ? "\"max_generations\":null" : ",\"max_generations\":null") < 0)
        return -1;
    if (buf_puts(out, "}}") < 0)
        return -1;
    return cut && ncut != 2 ? 1 : 0;
}

/* Keeps the live part of `live` (borrowed), made under `view`, as lt's text. 0, or -1 when out
 * of memory. A live part that cannot be cut is not kept (lt->text NULL). */
static int live_text_make(struct live_text *lt, const json_t *live, const struct sched_live *view)
{
    struct buf b = BUF_INIT;
    int rc;
    live_text_clear(lt);
    rc = live_tail(&b, live, lt->cut);
    if (rc != 0 || lt->cut[0] > lt->cut[1]) {
        buf_free(&b);
        return rc < 0 ? -1 : 0;
    }
    lt->text = buf_detach(&b, &lt->len);
    lt->view = *view;
    return lt->text ? 0 : -1;
}

/* Whether lt holds the live part for `view` (the same but for the clock). */
static int live_text_fresh(const struct live_text *lt, const struct sched_live *view)
{
    return lt->text && !memcmp(&lt->view.same, &view->same, sizeof view->same);
}

/* A clock value as text, as the progress object holds it (v: the cache's json_t of its kind,
 * set to the value); NULL when out of memory. */
static const char *clock_text(json_t *v, char *text, size_t cap, size_t *len)
{
    size_t n = json_dumpb(v, text, cap, JSON_COMPACT | JSON_ENCODE_ANY);
    if (n == 0 || n > cap)
        return NULL;
    *len = n;
    return text;
}

/* Appends lt's text with `view`'s clock values in their places. 0, or -1 when out of memory. */
static int live_text_put(struct methods_cache *cache, struct buf *out,
                         const struct live_text *lt, const struct sched_live *view)
{
    /* Compared as bytes, as the view's own fields are: a fresh cache matches no value. */
    if (!cache->elapsed_len || memcmp(&cache->elapsed, &view->elapsed_s, sizeof(double))) {
        cache->elapsed_len = 0;
        if (json_real_set(cache->clock_real, view->elapsed_s) < 0 ||
            !clock_text(cache->clock_real, cache->elapsed_text, sizeof cache->elapsed_text,
                        &cache->elapsed_len))
            return -1;
        cache->elapsed = view->elapsed_s;
    }
    if (!cache->inflight_len || cache->inflight != view->inflight) {
        cache->inflight_len = 0;
        if (json_integer_set(cache->clock_int, (json_int_t)view->inflight) < 0 ||
            !clock_text(cache->clock_int, cache->inflight_text, sizeof cache->inflight_text,
                        &cache->inflight_len))
            return -1;
        cache->inflight = view->inflight;
    }
    if (buf_reserve(out, lt->len + cache->elapsed_len + cache->inflight_len) < 0)
        return -1;
    buf_append(out, lt->text, lt->cut[0]);
    buf_append(out, cache->elapsed_text, cache->elapsed_len);
    buf_append(out, lt->text + lt->cut[0], lt->cut[1] - lt->cut[0]);
    buf_append(out, cache->inflight_text, cache->inflight_len);
    buf_append(out, lt->text + lt->cut[1], lt->len - lt->cut[1]);
    return 0;
}

/* Appends the live part of an active job: from lt when it is fresh for `view` (rc: what
 * sched_job_live returned), else from `live` (borrowed), keeping it in lt when it can. */
static int live_part(struct methods_cache *cache, struct buf *out, struct live_text *lt,
                     int rc, const struct sched_live *view, const json_t *live)
{
    if (rc == 1 && !live_text_fresh(lt, view)) {
        if (live_text_make(lt, live, view) < 0)
            return -1;
    }
    if (rc == 1 && lt->text)
        return live_text_put(cache, out, lt, view);
    live_text_clear(lt);
    return live_tail(out, live, NULL);
}

/* A summary (stolen) as a head: without its live part when `live`, without its closing
 * brace. Returns the text (its length in *len), or NULL when out of memory. */
static char *summary_head(json_t *summary, int live, size_t *len)
{
    char *text;
    if (!summary)
        return NULL;
    if (live) { /* the live part is appended per request */
        json_object_del(summary, "state");
        json_object_del(summary, "best_score");
        json_object_del(summary, "paused_reason");
        json_object_del(summary, "progress");
    }
    text = json_dumps(summary, JSON_COMPACT);
    json_decref(summary);
    if (text)
        *len = strlen(text) - 1;
    return text;
}

/* Makes slot's head for job `id` from the store (and, for an ended job, all of it); the slot
 * takes `live` as its key. */
static int summary_fill(struct methods *m, struct summary_slot *slot, const json_t *p, int64_t id,
                        json_t *live, struct rpc_error *e)
{
    json_t *job;
    char *text;
    size_t len = 0;
    int64_t got;
    if (methods_load_job(m, p, &got, &job, e) < 0)
        return -1;
    text = summary_head(methods_job_summary(m, id, job, 1), live != NULL, &len);
    json_decref(job);
    if (!text)
        return methods_oom(e);
    json_decref(slot->key);
    free(slot->head);
    live_text_clear(&slot->tail);
    slot->id = id;
    slot->key = json_incref(live);
    slot->head = text;
    slot->len = len;
    return 0;
}

static int m_job_get(struct methods *m, struct conn *c, const json_t *p, struct buf *out,
                     struct rpc_error *e)
{
    static const char *const known[] = {"job", NULL};
    struct methods_cache *cache;
    struct summary_slot *slot;
    struct sched_live view;
    json_t *live;
    json_int_t id;
    int rc, vrc;
    (void)c;
    if (rpc_check_fields(p, "params", known, e) < 0 ||
        rpc_get_job(p, "params", RPC_REQUIRED, &id, e) < 0)
        return -1;
    if (!(cache = job_cache(m)))
        return methods_oom(e);
    slot = &cache->slots[(uint64_t)id % SUMMARY_SLOTS];
    vrc = sched_job_live(m->sched, id, &view);
    if (vrc == 1 && slot->id == id && live_text_fresh(&slot->tail, &view)) {
        /* Nothing but the clock changed since the slot was made: no object built. */
        rc = buf_append(out, slot->head, slot->len) < 0 ||
             live_text_put(cache, out, &slot->tail, &view) < 0;
        return rc ? methods_oom(e) : 0;
    }
    live = sched_job_progress(m->sched, id);
    if ((slot->id != id || live_changed(live, slot->key)) &&
        summary_fill(m, slot, p, id, live, e) < 0) {
        json_decref(live);
        return -1;
    }
    rc = buf_append(out, slot->head, slot->len) < 0 ||
                 (live ? live_part(cache, out, &slot->tail, vrc, &view, live)
                       : buf_puts(out, "}")) < 0
             ? methods_oom(e)
             : 0;
    json_decref(live);
    return rc;
}

static int list_same_params(const struct methods_cache *cache, const char *project, int st,
                            json_int_t limit)
{
    return cache->list_valid && cache->list_state == st && cache->list_limit == limit &&
           (project ? cache->list_project && !strcmp(project, cache->list_project)
                    : !cache->list_project);
}

/* Makes job.list's rows again from the store. */
static int list_fill(struct methods *m, const char *project, int st, const char *state,
                     json_int_t limit, struct rpc_error *e)
{
    struct methods_cache *cache = m->cache;
    json_t *arr = NULL;
    char err[512];
    size_t i, n;
    uint64_t changes = store_changes(m->store);
    list_rows_free(cache);
    if (store_job_list(m->store, project, state, &arr, err, sizeof err) != 0)
        return methods_store_error(e, "listing jobs", err);
    n = json_array_size(arr);
    if (n > (size_t)limit)
        n = (size_t)limit;
    if ((project && !(cache->list_project = strdup(project))) ||
        (n && !(cache->rows = calloc(n, sizeof(*cache->rows))))) {
        json_decref(arr);
        list_rows_free(cache);
        return methods_oom(e);
    }
    /* The store lists oldest first; the protocol promises newest first. */
    for (i = 0; i < n; i++) {
        json_t *row = json_array_get(arr, json_array_size(arr) - 1 - i), *live;
        struct list_row *r = &cache->rows[i];
        r->id = json_integer_value(json_object_get(row, "id"));
        live = sched_job_progress(m->sched, r->id);
        r->live = live != NULL;
        json_decref(live);
        r->head = summary_head(methods_job_summary(m, r->id, row, 0), r->live, &r->len);
        cache->nrows = i + 1;
        if (!r->head) {
            json_decref(arr);
            list_rows_free(cache);
            return methods_oom(e);
        }
    }
    json_decref(arr);
    cache->list_state = st;
    cache->list_limit = limit;
    cache->list_changes = changes;
    cache->list_valid = 1;
    return 0;
}

/* A listed job as it is now: its view (vrc: what sched_job_live returned) and, when its kept
 * tail cannot be used, its progress object. */
struct row_now {
    struct sched_live view;
    int vrc;
    json_t *live;
};

#define LIST_ROWS_ON_STACK 16

static void rows_now_free(struct row_now *now, size_t n, struct row_now *on_stack)
{
    for (size_t i = 0; now && i < n; i++)
        json_decref(now[i].live);
    if (now != on_stack)
        free(now);
}

static int m_job_list(struct methods *m, struct conn *c, const json_t *p, struct buf *out,
                      struct rpc_error *e)
{
    static const char *const known[] = {"project", "state", "limit", NULL};
    static const char *const states[] = {"queued", "running", "done", "failed", "cancelled",
                                         NULL};
    const char *project = NULL;
    int st = -1, refill = 0;
    json_int_t limit = 100;
    struct methods_cache *cache;
    struct row_now on_stack[LIST_ROWS_ON_STACK], *now = NULL;
    size_t i;
    (void)c;
    if (rpc_check_fields(p, "params", known, e) < 0 ||
        rpc_get_string(p, "params", "project", RPC_OPTIONAL, &project, e) < 0 ||
        rpc_get_enum(p, "params", "state", RPC_OPTIONAL, states, &st, e) < 0 ||
        rpc_get_int(p, "params", "limit", RPC_OPTIONAL, 1, 1000, &limit, e) < 0 ||
        methods_check_name(project, "params.project", e) < 0)
        return -1;
    if (!(cache = job_cache(m)))
        return methods_oom(e);
    for (int pass = 0; pass < 2; pass++) {
        refill = !list_same_params(cache, project, st, limit) ||
                 cache->list_changes != store_changes(m->store);
        if (!refill) {
            now = cache->nrows <= LIST_ROWS_ON_STACK ? on_stack
                                                     : calloc(cache->nrows, sizeof(*now));
            if (!now)
                return methods_oom(e);
        }
        /* A job that started or ended since is no longer what its head was made for. */
        for (i = 0; !refill && i < cache->nrows; i++) {
            struct row_now *r = &now[i];
            r->live = NULL;
            r->vrc = sched_job_live(m->sched, cache->rows[i].id, &r->view);
            if (r->vrc != 0 && !(r->vrc == 1 && live_text_fresh(&cache->rows[i].tail, &r->view)) &&
                !(r->live = sched_job_progress(m->sched, cache->rows[i].id))) {
                i++; /* out of memory (the job is active): r is freed with the others */
                rows_now_free(now, i, on_stack);
                return methods_oom(e);
            }
            refill = (r->vrc != 0) != cache->rows[i].live;
        }
        if (!refill)
            break;
        rows_now_free(now, i, on_stack);
        now = NULL;
        if (pass == 1 || list_fill(m, project, st, st >= 0 ? states[st] : NULL, limit, e) < 0)
            return pass == 1 ? methods_oom(e) : -1;
    }
    int rc = buf_puts(out, "{\"jobs\":[") < 0;
    for (i = 0; !rc && i < cache->nrows; i++) {
        struct list_row *r = &cache->rows[i];
        rc = (i && buf_puts(out, ",") < 0) || buf_append(out, r->head, r->len) < 0 ||
             (!now[i].vrc ? buf_puts(out, "}")
              : now[i].live
                  ? live_part(cache, out, &r->tail, now[i].vrc, &now[i].view, now[i].live)
                  : live_text_put(cache, out, &r->tail, &now[i].view)) < 0;
    }
    rc = rc || buf_puts(out, "]}") < 0;
    rows_now_free(now, cache->nrows, on_stack);
    return rc ? methods_oom(e) : 0;
}

const struct method methods_status_table[] = {
    {.name = "job.get", .text = m_job_get},
    {.name = "job.list", .text = m_job_list},
    {.name = NULL},
};
