/* test_scheduler.c: daemon/scheduler.c and daemon/sched_*.c driving a real pool of scripted
 * workers (tests/support/sched-worker.py) and a real SQLite store in a temporary directory:
 * retries of accidents with backoff, a result that arrives after job.cancel, shutdown with
 * evaluations in flight and the resume after it, study resume, a store that refuses writes,
 * generations bred on libuv's thread pool (sched_breed.c) while the loop goes on.
 * Every check is on an outcome (states, rows, counts), never on how long something took.
 * Run from the repository root (scripts/run-tests does).
 */
#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <stdatomic.h>

#include <criterion/criterion.h>
#include <sqlite3.h>

#include "../daemon/sched_int.h" /* sizeof(struct slot), for the refused allocation below */
#include "../daemon/scheduler.h"
#include "../daemon/store.h"
#include "../daemon/store_int.h" /* the connection itself, to make it refuse writes */
#include "../mesh/metric_json.h"
#include "../proto/jobspec.h"
#include "../proto/studyspec.h"
#include "../util/sha256.h"
#include "support/alloc_fail.h" /* a generation that cannot be built */

#define WORKER "tests/support/sched-worker.py"


/* The fake adapter: three parameters, as a worker's describe answer gives them. */
static const char describe_json[] =
    "{\"version\": \"1.0\", \"limits\": {\"timeout_ms\": 600000}, \"parameters\": ["
    " {\"name\": \"a\", \"type\": \"real\", \"min\": 0, \"max\": 2, \"default\": 1,"
    "  \"meaning\": \"\"},"
    " {\"name\": \"b\", \"type\": \"real\", \"min\": 0, \"max\": 2, \"default\": 1,"
    "  \"meaning\": \"\"},"
    " {\"name\": \"c\", \"type\": \"int\", \"min\": 0, \"max\": 3, \"default\": 1,"
    "  \"meaning\": \"\"}]}";

static char dir[64], control[128], db_path[128], state_dir[128];
static char worker_path[PATH_MAX];
static char err[1024];

static uv_loop_t loop;
static struct pool pool;
static struct store *store;
static struct sched *sched;
static int pool_closed, sched_closed;

/* What one job's watcher saw. */
struct watch {
    int done;
    size_t progress; /* job.progress events */
    size_t hold_at;  /* > 0: create CONTROL/hold at this many progress events */
    size_t refuse_at; /* > 0: the store refuses writes from this many progress events on */
    char state[32], stop_reason[64], error[1024];
    double best_score;
    char stored_state[32]; /* the store's state when job.done arrived */
    long long meshes, cached; /* the live counters of the last job.progress */
    int paused, resumed;      /* job.state events: "paused", then "running" */
    int64_t id;               /* track_checkpoints: the job whose checkpoints are kept */
    int track_checkpoints;    /* keep every distinct checkpoint the store held, in order */
    char *checkpoints, *last_checkpoint;
    /* track_bytes: what each checkpoint of job `id` wrote (its row's GA state and the history
     * rows new since the one before), as the store holds it at each event */
    int track_bytes;
    int64_t seen_generation;   /* the generation of the last checkpoint seen */
    int64_t seen_rows;         /* the history rows it had */
    int64_t first_bytes;       /* written by the first checkpoint past generation 1 */
    int64_t late_bytes;        /* the most written by one at generation 20 or later */
    int64_t late_history;      /* the GA's history entries at the last checkpoint */
    int64_t most_appended;     /* the most entries one checkpoint past generation 1 added */
    int checkpoints_seen;
    /* track_observed: stored history entries seen with "observed", and how many of them
     * later lost it (rewritten: a candidate repeated the observation) */
    int track_observed;
    unsigned char seen_observed[256];
    int observed_rewritten;
    int same_state_at_done; /* job.done: the stored head and entries are the GA in memory */
};

/* Breeding as start() sets it up for the next scheduler (sched_int.h's test hooks). */
static int breed_inline;
static void (*breed_hook)(int64_t job, void *data);

static void control_file(const char *name, const char *text)
{
    char p[256];
    FILE *f;
    snprintf(p, sizeof p, "%s/%s", control, name);
    f = fopen(p, "w");
    cr_assert_not_null(f, "%s: %s", p, strerror(errno));
    fputs(text, f);
    fclose(f);
}

static void control_remove(const char *name)
{
    char p[256];
    snprintf(p, sizeof p, "%s/%s", control, name);
    unlink(p);
}

static int control_exists(const char *name)
{
    char p[256];
    snprintf(p, sizeof p, "%s/%s", control, name);
    return access(p, F_OK) == 0;
}

/* Requests the workers received (lines of CONTROL/requests). */
static size_t requests(void)
{
    char p[256];
    size_t n = 0;
    int c;
    FILE *f;
    snprintf(p, sizeof p, "%s/requests", control);
    if (!(f = fopen(p, "r")))
        return 0;
    while ((c = fgetc(f)) != EOF)
        n += c == '\n';
    fclose(f);
    return n;
}

/* The statistics every answer is built from: the current version, so nothing is outdated. */
static void write_stats_template(void)
{
    struct metric_stats st;
    json_t *j;
    char p[256];
    memset(&st, 0, sizeof st);
    st.version = METRIC_STATS_VERSION;
    st.nodes = 121;
    st.elements = 100;
    st.quads = 100;
    st.interior4 = 81;
    st.boundary2 = 36;
    st.area = 1;
    st.aspect_ratio_mean = 1.2;
    st.aspect_ratio_dev = 0.1;
    st.corner_angle_excess_mean = 3;
    st.corner_angle_excess_dev = 1;
    st.parallel_deviation_mean = 2;
    st.parallel_deviation_dev = 1;
    st.shape_elements = 100;
    st.shape_quads = 100;
    st.longest_edge = 0.1;
    j = metric_stats_to_json(&st);
    cr_assert_not_null(j);
    snprintf(p, sizeof p, "%s/stats.json", control);
    cr_assert_eq(json_dump_file(j, p, 0), 0);
    json_decref(j);
}

static void setup(void)
{
    cr_assert_eq(prctl(PR_SET_CHILD_SUBREAPER, 1), 0);
    cr_assert_not_null(realpath(WORKER, worker_path), "run from the repository root");
    strcpy(dir, "/tmp/test_scheduler.XXXXXX");
    cr_assert_not_null(mkdtemp(dir), "mkdtemp: %s", strerror(errno));
    snprintf(control, sizeof control, "%s/control", dir);
    snprintf(state_dir, sizeof state_dir, "%s/state", dir);
    snprintf(db_path, sizeof db_path, "%s/meshtune.db", dir);
    cr_assert_eq(mkdir(control, 0700), 0);
    write_stats_template();
    cr_assert_eq(uv_loop_init(&loop), 0);
}

static void teardown(void)
{
    char cmd[128];
    uv_loop_close(&loop);
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (system(cmd) != 0)
        fprintf(stderr, "test_scheduler: could not remove %s\n", dir);
}

TestSuite(scheduler, .init = setup, .fini = teardown, .timeout = 300);

static void on_pool_closed(struct pool *p)
{
    (void)p;
    pool_closed = 1;
}

static void on_sched_closed(void *data)
{
    *(int *)data = 1;
}

static void on_tick(uv_timer_t *t)
{
    (void)t;
}

/* Runs the loop until *flag is set, or cond() holds when cond is given. A repeating tick keeps
 * uv_run(UV_RUN_ONCE) from blocking in poll after a timer callback (the scheduler's retry
 * timer) got there: with nothing else due, poll would wait for input that never comes. A job
 * that ends first (*done, when given) can never get there: that fails the test instead of
 * hanging. The criterion timeout catches a real hang. */
static void run_loop(const int *flag, int (*cond)(void), const int *done)
{
    uv_timer_t t;
    uv_timer_init(&loop, &t);
    uv_timer_start(&t, on_tick, 5, 5);
    while (cond ? !cond() : !*flag) {
        cr_assert(!done || !*done, "the job ended before the state the test waits for");
        uv_run(&loop, UV_RUN_ONCE);
    }
    uv_close((uv_handle_t *)&t, NULL);
    uv_run(&loop, UV_RUN_NOWAIT); /* the close callback: t lives on this stack */
}

static void run_until(const int *flag)
{
    run_loop(flag, NULL, NULL);
}

static void run_until_cond(int (*cond)(void), const int *done)
{
    run_loop(NULL, cond, done);
}

/* A store, a pool of `workers` scripted workers and a scheduler over them. */
static void start(unsigned workers, unsigned max_retries)
{
    struct pool_options po = {.kill_grace_ms = 100, .restart_base_ms = 10};
    char *args[] = {control};
    struct adapter_entry e = {
        .name = "fake",
        .executable = worker_path,
        .args = args,
        .nargs = 1,
        .instances = workers,
        .timeout_ms = 600000,
    };
    struct sched_options so = {
        .state_dir = state_dir,
        .max_retries = max_retries,
        .retry_base_ms = 1,
        .pause_retry_ms = 5,
    };
    json_t *describe = json_loads(describe_json, 0, NULL);

    cr_assert_not_null(describe);
    pool_closed = sched_closed = 0;
    cr_assert_eq(store_open(db_path, &store, err, sizeof err), 0, "%s", err);
    cr_assert_eq(pool_init(&pool, &loop, &po), 0);
    cr_assert_eq(pool_add(&pool, &e, err, sizeof err), 0, "%s", err);
    cr_assert_eq(sched_new(&sched, &loop, &pool, store, &so, err, sizeof err), 0, "%s", err);
    sched->test.breed_inline = breed_inline;
    sched->test.breed_hook = breed_hook;
    cr_assert_eq(sched_add_adapter(sched, "fake", describe, workers, err, sizeof err), 0, "%s",
                 err);
    json_decref(describe);
}

/* Shuts everything down as the daemon does: the scheduler, then the pool, then the store. */
static void stop(void)
{
    sched_close(sched, on_sched_closed, &sched_closed);
    pool_close(&pool, on_pool_closed);
    run_until(&sched_closed);
    run_until(&pool_closed);
    store_close(store);
    store = NULL;
    sched = NULL;
}

/* A normalized job spec from job.submit params, as daemon/methods.c makes it. */
static struct jobspec make_spec(const char *params_json)
{
    json_t *params = json_loads(params_json, 0, NULL), *adapters, *describe;
    struct jobspec_limits lim = {0};
    struct rpc_error e = {0};
    struct jobspec js;
    cr_assert_not_null(params, "%s", params_json);
    describe = json_loads(describe_json, 0, NULL);
    json_object_set_new(describe, "formats", json_pack("[s]", "geo"));
    adapters = json_pack("{s:o}", "fake", describe);
    cr_assert_eq(jobspec_validate(params, adapters, &lim, &js, &e), 0, "%s", e.message);
    json_decref(params);
    json_decref(adapters);
    return js;
}

#define GEOMETRY "\"geometry\": {\"format\": \"geo\", \"content\": \"Point(1) = {0, 0, 0};\\n\"}"
#define VARIABLES "\"variables\": [{\"name\": \"a\"}, {\"name\": \"b\"}, {\"name\": \"c\"}]"
#define GA(n) "\"ga\": {\"preset\": \"fast\", \"overrides\": {\"initial_population\": 6," \
              " \"population\": 4, \"max_generations\": 4, \"max_iterations\": " #n "}}"
static const char job_params[] = "{\"adapter\": \"fake\", " GEOMETRY ", " VARIABLES ", " GA(18)
                                 ", \"seed\": 7}";

static const char job_params_other_seed[] = "{\"adapter\": \"fake\", " GEOMETRY ", " VARIABLES
                                           ", " GA(18) ", \"seed\": 8}";

static int64_t submit(const char *params_json)
{
    struct jobspec js = make_spec(params_json);
    int64_t id = 0;
    cr_assert_eq(sched_submit(sched, js.spec, js.geometry, js.geometry_len, &id, err, sizeof err),
                 0, "%s", err);
    jobspec_free(&js);
    return id;
}

/* A 4 x 3 study of a and b, as daemon/methods.c turns job.submit's "study" into a job. */
static int64_t submit_study(void)
{
    static const char p[] =
        "{\"adapter\": \"fake\", " GEOMETRY ", \"fixed\": {\"c\": 2}, \"study\": {"
        "\"x\": {\"name\": \"a\", \"min\": 0.2, \"max\": 1.8, \"steps\": 4},"
        "\"y\": {\"name\": \"b\", \"min\": 0.2, \"max\": 1.8, \"steps\": 3}}}";
    json_t *params = json_loads(p, 0, NULL), *jp = NULL, *study = NULL;
    struct rpc_error e = {0};
    struct jobspec js;
    char *text;
    int64_t id = 0;
    cr_assert_not_null(params);
    cr_assert_eq(studyspec_split(params, &jp, &study, &e), 0, "%s", e.message);
    text = json_dumps(jp, 0);
    js = make_spec(text);
    free(text);
    cr_assert_eq(studyspec_attach(js.spec, study, &e), 0, "%s", e.message);
    cr_assert_eq(sched_submit(sched, js.spec, js.geometry, js.geometry_len, &id, err, sizeof err),
                 0, "%s", err);
    jobspec_free(&js);
    json_decref(jp);
    json_decref(params);
    return id;
}

static void query_only(int on);

/* Appends the job's stored checkpoint to w->checkpoints when it changed. */
static void note_checkpoint(struct watch *w)
{
    json_t *row = NULL;
    char *text;
    if (!w->track_checkpoints)
        return;
    cr_assert_eq(store_job_get(store, w->id, &row, err, sizeof err), 0, "%s", err);
    /* the head and the history entries stored apart: the whole state */
    json_object_del(row, "updated");
    json_t *state = json_pack("{s:O, s:O}", "checkpoint", json_object_get(row, "checkpoint"),
                              "history", json_object_get(row, "checkpoint_history"));
    cr_assert_not_null(state);
    text = json_dumps(state, JSON_COMPACT | JSON_SORT_KEYS | JSON_ENCODE_ANY);
    json_decref(state);
    json_decref(row);
    cr_assert_not_null(text);
    if (w->last_checkpoint && !strcmp(text, w->last_checkpoint)) {
        free(text);
        return;
    }
    size_t have = w->checkpoints ? strlen(w->checkpoints) : 0;
    w->checkpoints = realloc(w->checkpoints, have + strlen(text) + 2);
    cr_assert_not_null(w->checkpoints);
    sprintf(w->checkpoints + have, "%s\n", text);
    free(w->last_checkpoint);
    w->last_checkpoint = text;
}

static int64_t sql_int2_on(struct store *s, const char *sql, int64_t a, int64_t b)
{
    sqlite3_stmt *st;
    int64_t v = -1;
    cr_assert_eq(sqlite3_prepare_v2(s->db, sql, -1, &st, NULL), SQLITE_OK, "%s: %s", sql,
                 sqlite3_errmsg(s->db));
    sqlite3_bind_int64(st, 1, a);
    sqlite3_bind_int64(st, 2, b);
    if (sqlite3_step(st) == SQLITE_ROW)
        v = sqlite3_column_int64(st, 0);
    sqlite3_finalize(st);
    return v;
}

static int64_t sql_int(const char *sql, int64_t a, int64_t b)
{
    return sql_int2_on(store, sql, a, b);
}

static int64_t sql_int_on(struct store *s, const char *sql, int64_t a)
{
    return sql_int2_on(s, sql, a, 0);
}

/* Notes what the checkpoint written since the last event cost in bytes: its GA state and the
 * history rows it appended. */
static void note_checkpoint_bytes(struct watch *w)
{
    int64_t gen, rows, hist, bytes;
    if (!w->track_bytes)
        return;
    gen = sql_int("SELECT generation FROM jobs WHERE id = ?1 AND checkpoint IS NOT NULL", w->id, 0);
    if (gen < 0 || gen == w->seen_generation)
        return;
    rows = sql_int("SELECT count(*) FROM job_ga_history WHERE job_id = ?1", w->id, 0);
    /* the GA's history, however it is stored: counted in the head, or inline */
    hist = sql_int("SELECT coalesce(json_extract(checkpoint, '$.history_length'),"
                   " json_array_length(checkpoint, '$.history')) FROM jobs WHERE id = ?1",
                   w->id, 0);
    bytes = sql_int("SELECT length(checkpoint) FROM jobs WHERE id = ?1", w->id, 0) +
            sql_int("SELECT coalesce(sum(length(entry)), 0) FROM job_ga_history"
                    " WHERE job_id = ?1 AND seq >= ?2", w->id, w->seen_rows);
    if (w->seen_generation >= 1) {
        if (!w->first_bytes)
            w->first_bytes = bytes;
        if (hist - w->late_history > w->most_appended)
            w->most_appended = hist - w->late_history;
    }
    if (gen >= 20 && bytes > w->late_bytes)
        w->late_bytes = bytes;
    w->seen_generation = gen;
    w->seen_rows = rows;
    w->late_history = hist;
    w->checkpoints_seen++;
}

/* The stored checkpoint of job id read back into a GA and serialized whole (a new string). */
static char *stored_state_text(int64_t id)
{
    json_t *row = NULL, *state;
    struct ga *ga;
    char *text;
    cr_assert_eq(store_job_get(store, id, &row, err, sizeof err), 0, "%s", err);
    ga = ga_from_json_history(json_object_get(row, "checkpoint"),
                              json_object_get(row, "checkpoint_history"), err, sizeof err);
    cr_assert_not_null(ga, "%s", err);
    state = ga_to_json(ga);
    text = json_dumps(state, JSON_COMPACT);
    cr_assert_not_null(text);
    json_decref(state);
    ga_free(ga);
    json_decref(row);
    return text;
}

static void note_observed(struct watch *w, const char *method)
{
    json_t *row = NULL, *e;
    size_t k;
    if (!w->track_observed)
        return;
    cr_assert_eq(store_job_get(store, w->id, &row, err, sizeof err), 0, "%s", err);
    json_array_foreach(json_object_get(row, "checkpoint_history"), k, e) {
        if (k >= sizeof w->seen_observed)
            break;
        if (json_is_true(json_object_get(e, "observed")))
            w->seen_observed[k] = 1;
        else if (w->seen_observed[k] == 1) {
            w->seen_observed[k] = 2;
            w->observed_rewritten++;
        }
    }
    json_decref(row);
    if (!strcmp(method, "job.done")) {
        /* the last checkpoint is committed before job.done: the store holds the GA as it is */
        for (struct sched_job *j = sched->jobs; j; j = j->next)
            if (j->id == w->id) {
                json_t *mem = ga_to_json(j->ga);
                char *a = json_dumps(mem, JSON_COMPACT), *b = stored_state_text(w->id);
                w->same_state_at_done = !strcmp(a, b);
                free(a);
                free(b);
                json_decref(mem);
            }
    }
}

static void on_event(const char *method, json_t *event, void *data)
{
    struct watch *w = data;
    if (strcmp(method, "job.state"))
        note_checkpoint(w);
    note_checkpoint_bytes(w);
    note_observed(w, method);
    if (!strcmp(method, "job.progress")) {
        w->progress++;
        w->meshes = json_integer_value(json_object_get(event, "meshes"));
        w->cached = json_integer_value(json_object_get(event, "cached"));
        if (w->hold_at && w->progress == w->hold_at)
            control_file("hold", "");
        if (w->refuse_at && w->progress == w->refuse_at)
            query_only(1);
        return;
    }
    if (!strcmp(method, "job.state")) {
        const char *state = json_string_value(json_object_get(event, "state"));
        cr_assert(state, "job.state without a state");
        if (!strcmp(state, "paused")) {
            cr_expect_eq(w->paused, w->resumed, "paused twice without resuming");
            cr_expect(json_is_string(json_object_get(event, "paused_reason")));
            w->paused++;
        } else {
            /* A watcher may have come while the job was paused: it sees the resume only. */
            cr_expect_str_eq(state, "running");
            w->resumed++;
        }
        return;
    }
    cr_assert_str_eq(method, "job.done");
    cr_assert_eq(w->done, 0, "job.done twice");
    w->done = 1;
    snprintf(w->state, sizeof w->state, "%s",
             json_string_value(json_object_get(event, "state")));
    snprintf(w->stop_reason, sizeof w->stop_reason, "%s",
             json_string_value(json_object_get(event, "stop_reason")));
    snprintf(w->error, sizeof w->error, "%s",
             json_is_string(json_object_get(event, "error"))
                 ? json_string_value(json_object_get(event, "error"))
                 : "");
    w->best_score = json_is_number(json_object_get(event, "best_score"))
                        ? json_number_value(json_object_get(event, "best_score"))
                        : NAN;
    /* job.done promises the final state is committed: the store says so already. */
    {
        json_t *row = NULL;
        int64_t id = json_integer_value(json_object_get(event, "job"));
        cr_assert_eq(store_job_summary(store, id, &row, err, sizeof err), 0, "%s", err);
        snprintf(w->stored_state, sizeof w->stored_state, "%s",
                 json_string_value(json_object_get(row, "state")));
        json_decref(row);
    }
}

static void watch(int64_t id, struct watch *w)
{
    struct sched_watch *sw;
    cr_assert_eq(sched_watch(sched, id, on_event, w, &sw), 0);
}

static json_t *job_row(int64_t id)
{
    json_t *row = NULL;
    cr_assert_eq(store_job_summary(store, id, &row, err, sizeof err), 0, "%s", err);
    return row;
}

static const char *row_state(json_t *row)
{
    return json_string_value(json_object_get(row, "state"));
}

static int line_cmp(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

/* The job's trajectory as sorted "generation:clone_key" lines (a new string): which
 * evaluations each generation holds. Within a generation the order is the workers' timing. */
static char *trajectory(int64_t id)
{
    json_t *evals = NULL, *e;
    size_t i, n = 0, k;
    char **lines, *out;
    cr_assert_eq(store_job_evals(store, id, &evals, err, sizeof err), 0, "%s", err);
    k = json_array_size(evals);
    lines = calloc(k + 1, sizeof *lines);
    out = calloc(k * 80 + 1, 1);
    cr_assert(lines && out);
    json_array_foreach(evals, i, e) {
        lines[i] = malloc(80);
        cr_assert_not_null(lines[i]);
        snprintf(lines[i], 80, "%d:%s\n",
                 (int)json_integer_value(json_object_get(e, "generation")),
                 json_string_value(json_object_get(e, "clone_key")));
    }
    qsort(lines, k, sizeof *lines, line_cmp);
    for (i = 0; i < k; i++) {
        n += (size_t)sprintf(out + n, "%s", lines[i]);
        free(lines[i]);
    }
    free(lines);
    json_decref(evals);
    return out;
}

static int64_t evaluations_stored(void)
{
    json_t *a = NULL;
    int64_t n;
    char hash[65];
    json_t *row = NULL;
    /* Every job of these tests has the same geometry: the first job's hash. */
    cr_assert_eq(store_job_summary(store, 1, &row, err, sizeof err), 0, "%s", err);
    snprintf(hash, sizeof hash, "%s", json_string_value(json_object_get(row, "geometry_hash")));
    json_decref(row);
    cr_assert_eq(store_history_query(store, hash, NULL, NULL, STORE_LIST_MAX, &a, err, sizeof err), 0,
                 "%s", err);
    n = (int64_t)json_array_size(a);
    json_decref(a);
    return n;
}

static int holding(void)
{
    return control_exists("holding");
}

/* ---- the reference run every interrupted run is compared with ---- */

struct outcome {
    char state[32], stop_reason[64];
    double best_score;
    char *trajectory;
    size_t progress; /* job.progress events */
    long long meshed, cached; /* the job's trajectory rows, by whether it meshed them */
};

static void rows_meshed_cached(int64_t id, long long *meshed, long long *cached);

static void run_through(int64_t (*submit_job)(void), struct outcome *o)
{
    struct watch w = {0};
    int64_t id;
    start(1, 3);
    id = submit_job();
    watch(id, &w);
    run_until(&w.done);
    cr_assert_str_eq(w.stored_state, w.state);
    snprintf(o->state, sizeof o->state, "%s", w.state);
    snprintf(o->stop_reason, sizeof o->stop_reason, "%s", w.stop_reason);
    o->best_score = w.best_score;
    o->trajectory = trajectory(id);
    o->progress = w.progress;
    rows_meshed_cached(id, &o->meshed, &o->cached);
    stop();
}

/* What the watcher of job `id` saw and what the store holds match the reference run; frees
 * the reference's trajectory. */
static void expect_same(const struct watch *w, int64_t id, struct outcome *ref)
{
    char *traj = trajectory(id);
    cr_expect_str_eq(w->state, ref->state);
    cr_expect_str_eq(w->stored_state, ref->state);
    cr_expect_str_eq(w->stop_reason, ref->stop_reason);
    cr_expect_eq(w->best_score, ref->best_score, "%.17g vs %.17g", w->best_score,
                 ref->best_score);
    cr_expect_str_eq(traj, ref->trajectory);
    free(traj);
    free(ref->trajectory);
}

static int64_t submit_ga_job(void)
{
    return submit(job_params);
}

/* A second database for the reference, so the run under test starts from an empty store. */
static void use_db(const char *name)
{
    snprintf(db_path, sizeof db_path, "%s/%s", dir, name);
}

/* The reference run of submit_job, on a database of its own, which then leaves the test's
 * own empty database to the run under test. */
static void reference_run(int64_t (*submit_job)(void), struct outcome *ref)
{
    use_db("reference.db");
    run_through(submit_job, ref);
    cr_assert_str_eq(ref->state, "done");
    control_remove("requests");
    use_db("meshtune.db");
}

/* ---- tests ---- */

Test(scheduler, a_job_runs_to_its_budget_and_done_follows_the_commit)
{
    struct outcome o;
    run_through(submit_ga_job, &o);
    cr_expect_str_eq(o.state, "done");
    cr_expect_str_eq(o.stop_reason, "max_iterations");
    cr_expect(isfinite(o.best_score));
    cr_expect_gt(strlen(o.trajectory), 0);
    free(o.trajectory);
}

Test(scheduler, accidents_are_retried_with_backoff_and_never_cached)
{
    struct watch w = {0};
    int64_t id;
    control_file("env-fail", "2"); /* the reference fails twice, then answers */
    start(1, 3);
    id = submit(job_params);
    watch(id, &w);
    run_until(&w.done);
    cr_expect_str_eq(w.state, "done");
    cr_expect_str_eq(w.stored_state, "done");
    {
        json_t *row = job_row(id);
        /* Every evaluation the job counted is a success: the two accidents are not rows. */
        cr_expect_eq(json_integer_value(json_object_get(row, "failures")), 0);
        json_decref(row);
    }
    /* Three requests for the reference (two accidents and the answer), and the store holds
     * one evaluation per distinct parameter set meshed. */
    cr_expect_eq((int64_t)requests(), evaluations_stored() + 2, "requests %zu, stored %lld",
                 requests(), (long long)evaluations_stored());
    stop();
}

Test(scheduler, accidents_past_the_retries_fail_the_job_with_the_reason)
{
    struct watch w = {0};
    int64_t id;
    control_file("env-fail", "100");
    start(1, 2);
    id = submit(job_params);
    watch(id, &w);
    run_until(&w.done);
    cr_expect_str_eq(w.state, "failed");
    cr_expect_str_eq(w.stop_reason, "environment");
    cr_expect(strstr(w.error, "SIGKILL from outside") != NULL, "%s", w.error);
    cr_expect_str_eq(w.stored_state, "failed");
    cr_expect_eq(requests(), 3, "one try and two retries, got %zu", requests());
    cr_expect_eq(evaluations_stored(), 0, "an accident was cached");
    stop();
}

static int job_inflight(void)
{
    json_t *st = sched_stats(sched);
    int n = (int)json_integer_value(json_object_get(st, "inflight"));
    json_decref(st);
    return n > 0 && holding();
}

Test(scheduler, a_result_after_cancel_is_stored_as_a_fact_and_the_job_stays_cancelled)
{
    struct watch w = {0};
    int64_t id;
    char *traj;
    control_file("hold", "");
    start(1, 3);
    id = submit(job_params);
    watch(id, &w);
    run_until_cond(job_inflight, &w.done); /* the reference is in a worker's hands */
    cr_assert_eq(sched_cancel(sched, id, err, sizeof err), 0, "%s", err);
    control_remove("hold"); /* its answer arrives after the cancel */
    run_until(&w.done);
    cr_expect_str_eq(w.state, "cancelled");
    cr_expect_str_eq(w.stop_reason, "cancelled");
    cr_expect_str_eq(w.stored_state, "cancelled");
    /* The mesh is a fact about its parameters: stored, so the next job finds it ... */
    cr_expect_eq(evaluations_stored(), 1);
    /* ... but the cancelled job did not go on with it: no trajectory row, no default. */
    traj = trajectory(id);
    cr_expect_str_eq(traj, "", "the cancelled job recorded: %s", traj);
    free(traj);
    {
        json_t *row = job_row(id);
        cr_expect(json_is_null(json_object_get(row, "default_eval")));
        cr_expect_str_eq(row_state(row), "cancelled");
        json_decref(row);
    }
    stop();
}

/* Submits a job on `workers` workers, shuts down once hold_at progress notes in (an evaluation
 * then held in its worker, so in flight: the shutdown's, never stored), and resumes it; w2
 * watches the resumed run to its end. Returns the job's id; the scheduler is left running. */
static int64_t run_interrupted_then(int64_t (*submit_job)(void), unsigned workers,
                                    size_t hold_at, void (*between)(int64_t id),
                                    struct watch *w2)
{
    struct watch w = {0};
    int64_t id;
    w.hold_at = hold_at;
    start(workers, 3);
    id = submit_job();
    watch(id, &w);
    run_until_cond(holding, &w.done);
    cr_assert_eq(w.done, 0);
    stop();
    control_remove("hold");
    control_remove("holding");
    if (between)
        between(id);

    start(workers, 3);
    cr_assert_eq(sched_resume(sched, err, sizeof err), 0, "%s", err);
    watch(id, w2);
    run_until(&w2->done);
    return id;
}

static int64_t run_interrupted(int64_t (*submit_job)(void), unsigned workers, size_t hold_at,
                               struct watch *w2)
{
    return run_interrupted_then(submit_job, workers, hold_at, NULL, w2);
}

Test(scheduler, shutdown_with_evaluations_in_flight_then_resume_gives_the_same_result)
{
    struct outcome ref;
    struct watch w2 = {0};
    int64_t id;

    reference_run(submit_ga_job, &ref);
    /* a few evaluations in, the next one is held in the worker */
    id = run_interrupted(submit_ga_job, 2, 5, &w2);
    expect_same(&w2, id, &ref);
    stop();
}

/* The evaluation held in the worker answers after the shutdown began: the answer is stored
 * (a fact about its parameters) but not told, and the resumed job asks for it again. It finds
 * it in the store as its own mesh, not as one from the cache: the same rows, meshed and cached,
 * as the run never interrupted. */
Test(scheduler, an_answer_during_shutdown_is_the_jobs_own_mesh_after_the_resume)
{
    struct outcome ref;
    struct watch w = {0}, w2 = {0};
    long long meshed, cached;
    int64_t id;

    reference_run(submit_ga_job, &ref);
    w.hold_at = 5;
    start(1, 3);
    id = submit_ga_job();
    watch(id, &w);
    run_until_cond(holding, &w.done);
    cr_assert_eq(w.done, 0);
    sched_close(sched, on_sched_closed, &sched_closed);
    control_remove("hold"); /* its answer arrives while the scheduler closes */
    control_remove("holding");
    run_until(&sched_closed);
    pool_close(&pool, on_pool_closed);
    run_until(&pool_closed);
    store_close(store);
    store = NULL;
    sched = NULL;

    start(1, 3);
    cr_assert_eq(sched_resume(sched, err, sizeof err), 0, "%s", err);
    watch(id, &w2);
    run_until(&w2.done);
    rows_meshed_cached(id, &meshed, &cached);
    cr_expect_eq(meshed, ref.meshed, "meshed rows %lld, uninterrupted %lld", meshed, ref.meshed);
    cr_expect_eq(cached, ref.cached, "cached rows %lld, uninterrupted %lld", cached, ref.cached);
    cr_expect_eq(w2.meshes, ref.meshed, "live meshes %lld", (long long)w2.meshes);
    expect_same(&w2, id, &ref);
    stop();
}

/* Rewrites job id's stored checkpoint as a daemon of schema version 5 wrote it: the whole GA
 * state in the row (its history inline), no history rows. */
static void inline_the_history(int64_t id)
{
    struct store *s;
    json_t *row = NULL, *state;
    char *text;
    sqlite3_stmt *st;
    cr_assert_eq(store_open(db_path, &s, err, sizeof err), 0, "%s", err);
    cr_assert_eq(store_job_get(s, id, &row, err, sizeof err), 0, "%s", err);
    state = json_object_get(row, "checkpoint");
    cr_assert(json_is_object(state), "no checkpoint to rewrite");
    cr_assert_gt(json_array_size(json_object_get(row, "checkpoint_history")), 6u);
    cr_assert_eq(json_integer_value(json_object_get(state, "history_length")),
                 (json_int_t)json_array_size(json_object_get(row, "checkpoint_history")));
    json_object_del(state, "history_length");
    json_object_set(state, "history", json_object_get(row, "checkpoint_history"));
    text = json_dumps(state, JSON_COMPACT);
    cr_assert_not_null(text);
    cr_assert_eq(sqlite3_prepare_v2(s->db, "UPDATE jobs SET checkpoint = ?1, "
                                    "checkpoint_history = 0 WHERE id = ?2", -1, &st, NULL),
                 SQLITE_OK);
    sqlite3_bind_text(st, 1, text, -1, SQLITE_STATIC);
    sqlite3_bind_int64(st, 2, id);
    cr_assert_eq(sqlite3_step(st), SQLITE_DONE);
    sqlite3_finalize(st);
    cr_assert_eq(sqlite3_exec(s->db, "DELETE FROM job_ga_history", NULL, NULL, NULL), SQLITE_OK);
    free(text);
    json_decref(row);
    store_close(s);
}

/* A checkpoint written before the history was stored apart (schema version 5: the whole state
 * in the job row) resumes as one written now: the same course and result as the run never
 * interrupted, and the next checkpoint stores its entries as rows. */
Test(scheduler, a_checkpoint_with_its_history_inline_resumes_to_the_same_result)
{
    struct outcome ref;
    struct watch w2 = {0};
    json_t *row = NULL;
    int64_t id;

    reference_run(submit_ga_job, &ref);
    id = run_interrupted_then(submit_ga_job, 2, 11, inline_the_history, &w2);
    expect_same(&w2, id, &ref);
    cr_assert_eq(store_job_get(store, id, &row, err, sizeof err), 0, "%s", err);
    cr_expect_null(json_object_get(json_object_get(row, "checkpoint"), "history"));
    cr_expect_eq(json_integer_value(json_object_get(json_object_get(row, "checkpoint"),
                                                    "history_length")),
                 (json_int_t)json_array_size(json_object_get(row, "checkpoint_history")));
    cr_expect_gt(json_array_size(json_object_get(row, "checkpoint_history")), 6u);
    json_decref(row);
    stop();
}

/* A second job of the same geometry learns from the first's evaluations (observations in its
 * history, one of them repeated by its seeded defaults). Interrupted twice, it resumes from
 * its stored entries to the result of the run never interrupted. */
static int64_t submit_two_jobs(void)
{
    struct watch w = {0};
    int64_t first = submit(job_params);
    watch(first, &w);
    run_until(&w.done);
    return submit(job_params_other_seed);
}

/* Shuts down once the job watched by w holds an evaluation in its worker. */
static void stop_when_holding(struct watch *w)
{
    run_until_cond(holding, &w->done);
    cr_assert_eq(w->done, 0);
    stop();
    control_remove("hold");
    control_remove("holding");
}

Test(scheduler, a_job_that_learnt_from_another_resumes_twice_to_the_same_result)
{
    struct outcome ref;
    struct watch w1 = {0}, w2 = {0}, w3 = {0};
    json_t *row = NULL, *entries, *e;
    size_t observed = 0, k;
    int64_t id;

    reference_run(submit_two_jobs, &ref);
    start(2, 3);
    id = submit_two_jobs();
    w1.hold_at = 4;
    watch(id, &w1);
    stop_when_holding(&w1);
    start(2, 3);
    /* the first interruption's checkpoint holds the observations as rows */
    cr_assert_eq(store_job_get(store, id, &row, err, sizeof err), 0, "%s", err);
    entries = json_object_get(row, "checkpoint_history");
    json_array_foreach(entries, k, e)
        observed += json_is_true(json_object_get(e, "observed"));
    cr_expect_gt(observed, 0u, "no observation among %zu entries", json_array_size(entries));
    json_decref(row);
    cr_assert_eq(sched_resume(sched, err, sizeof err), 0, "%s", err);
    w2.hold_at = 6;
    watch(id, &w2);
    stop_when_holding(&w2);
    start(2, 3);
    cr_assert_eq(sched_resume(sched, err, sizeof err), 0, "%s", err);
    watch(id, &w3);
    run_until(&w3.done);
    expect_same(&w3, id, &ref);
    stop();
}

/* A checkpoint whose history rows are not all there (a file damaged outside the daemon) is
 * not resumed from less: that job fails, naming why, and the other jobs resume. */
Test(scheduler, a_checkpoint_missing_history_rows_fails_its_job_and_the_others_resume)
{
    struct watch w = {0}, w2 = {0};
    int64_t id, other;
    json_t *row;
    w.hold_at = 11;
    start(2, 3);
    id = submit_ga_job();
    other = submit(job_params_other_seed);
    watch(id, &w);
    stop_when_holding(&w);
    {
        struct store *s;
        cr_assert_eq(store_open(db_path, &s, err, sizeof err), 0, "%s", err);
        cr_assert_gt(sql_int_on(s, "SELECT count(*) FROM job_ga_history WHERE job_id = ?1", id),
                     3);
        char sql[96];
        snprintf(sql, sizeof sql, "DELETE FROM job_ga_history WHERE seq = 2 AND job_id = %lld",
                 (long long)id);
        cr_assert_eq(sqlite3_exec(s->db, sql, NULL, NULL, NULL), SQLITE_OK);
        store_close(s);
    }
    start(2, 3);
    cr_assert_eq(sched_resume(sched, err, sizeof err), 0, "%s", err);
    row = job_row(id);
    cr_expect_str_eq(row_state(row), "failed");
    cr_expect(strstr(json_string_value(json_object_get(row, "error")), "checkpoint history"),
              "%s", json_string_value(json_object_get(row, "error")));
    json_decref(row);
    watch(other, &w2);
    run_until(&w2.done);
    cr_expect_str_eq(w2.state, "done", "%s", w2.error);
    stop();
}

/* A space of 16 points, so that a later generation's children repeat observations the
 * earlier checkpoints stored: the stored entry is rewritten without its "observed" flag. */
#define TINY_VARIABLES "\"variables\": [{\"name\": \"a\", \"bits\": 2}, {\"name\": \"c\"}]," \
                       " \"fixed\": {\"b\": 1}"
#define TINY_GA(n) "\"ga\": {\"preset\": \"fast\", \"overrides\": {\"initial_population\": 3," \
                   " \"population\": 3, \"max_generations\": 12, \"max_iterations\": " #n "," \
                   " \"converge_n\": 0, \"mutation\": 0.3}}"
static const char tiny_first[] = "{\"adapter\": \"fake\", " GEOMETRY ", " TINY_VARIABLES ", "
                                 TINY_GA(8) ", \"seed\": 3}";
static const char tiny_second[] = "{\"adapter\": \"fake\", " GEOMETRY ", " TINY_VARIABLES ", "
                                  TINY_GA(30) ", \"seed\": 4}";

Test(scheduler, an_observation_a_later_generation_repeats_is_rewritten_in_the_stored_history)
{
    struct watch w1 = {0}, w = {0};
    start(1, 3);
    watch(submit(tiny_first), &w1);
    run_until(&w1.done);
    cr_assert_str_eq(w1.state, "done", "%s", w1.error);
    w.id = submit(tiny_second);
    w.track_observed = 1;
    watch(w.id, &w);
    run_until(&w.done);
    cr_assert_str_eq(w.state, "done", "%s", w.error);
    cr_expect_gt(w.observed_rewritten, 0, "no stored observation was repeated later");
    cr_expect(w.same_state_at_done, "the stored checkpoint is not the GA in memory");
    stop();
}

/* A long job's checkpoints: each writes the GA state's head and the few history entries the
 * generation added, so the bytes one writes at generation 40 are those it wrote at
 * generation 2, however long the history has grown (a checkpoint holding the whole history
 * writes ten times as many there). */
#define LONG_GA "\"ga\": {\"preset\": \"fast\", \"overrides\": {\"initial_population\": 6," \
                " \"population\": 4, \"max_generations\": 45, \"max_iterations\": 500," \
                " \"converge_n\": 0, \"mutation\": 0.2, \"clone_retries\": 50}}"
static const char long_job_params[] = "{\"adapter\": \"fake\", " GEOMETRY ", " VARIABLES ", "
                                      LONG_GA ", \"seed\": 11}";

Test(scheduler, a_checkpoint_writes_as_many_bytes_at_generation_40_as_at_generation_2)
{
    struct watch w = {0};
    start(2, 3);
    w.id = submit(long_job_params);
    w.track_bytes = 1;
    watch(w.id, &w);
    run_until(&w.done);
    cr_assert_str_eq(w.state, "done", "%s", w.error);
    cr_assert_str_eq(w.stop_reason, "max_generations");
    cr_assert_geq(w.seen_generation, 40);
    cr_assert_gt(w.checkpoints_seen, 20, "%d checkpoints seen", w.checkpoints_seen);
    cr_assert_gt(w.late_history, 120, "a long history: %lld entries",
                 (long long)w.late_history);
    cr_assert_gt(w.first_bytes, 0);
    cr_expect_leq(w.most_appended, 8, "a checkpoint appended %lld entries",
                  (long long)w.most_appended);
    cr_expect_leq(w.late_bytes, w.first_bytes + w.first_bytes / 4,
                  "%lld bytes written at generation >= 20, %lld at generation 2",
                  (long long)w.late_bytes, (long long)w.first_bytes);
    stop();
}

/* The job's trajectory rows meshed by it (clone false) and found in the store (clone true):
 * what the live counters "meshes" and "cached" count. */
static void rows_meshed_cached(int64_t id, long long *meshed, long long *cached)
{
    json_t *evals = NULL, *e;
    size_t i;
    *meshed = *cached = 0;
    cr_assert_eq(store_job_evals(store, id, &evals, err, sizeof err), 0, "%s", err);
    json_array_foreach(evals, i, e) {
        if (json_is_true(json_object_get(e, "clone")))
            ++*cached;
        else
            ++*meshed;
    }
    json_decref(evals);
}

/* After a restart mid-job the live counters go on from what the job had done before it, as
 * its stored rows do, and replayed rows are not counted twice. */
Test(scheduler, live_counters_after_a_resume_are_the_trajectorys)
{
    struct watch w2 = {0};
    long long meshed, cached;
    int64_t id = run_interrupted(submit_ga_job, 2, 5, &w2);

    cr_assert_str_eq(w2.state, "done");
    rows_meshed_cached(id, &meshed, &cached);
    cr_expect_gt(meshed, 0);
    cr_expect_eq(w2.meshes, meshed, "live meshes %lld, rows meshed %lld", w2.meshes, meshed);
    cr_expect_eq(w2.cached, cached, "live cached %lld, rows cached %lld", w2.cached, cached);
    stop();
}

Test(scheduler, a_study_resumed_after_shutdown_records_every_point_once)
{
    struct outcome ref;
    struct watch w2 = {0};
    int64_t id;

    use_db("reference.db");
    run_through(submit_study, &ref);
    cr_assert_str_eq(ref.state, "done");
    cr_assert_str_eq(ref.stop_reason, "grid_complete");

    use_db("meshtune.db");
    id = run_interrupted(submit_study, 1, 4, &w2);
    /* 12 points and the reference, each once, as in the uninterrupted run. */
    expect_same(&w2, id, &ref);
    stop();
}

static int job_paused_id;
static char paused_reason[600];
static int job_paused(void)
{
    json_t *p = sched_job_progress(sched, job_paused_id);
    int paused = p && !strcmp(json_string_value(json_object_get(p, "state")), "paused");
    if (paused)
        snprintf(paused_reason, sizeof paused_reason, "%s",
                 json_string_value(json_object_get(p, "paused_reason")));
    json_decref(p);
    return paused;
}

static void query_only(int on)
{
    char *msg = NULL;
    cr_assert_eq(sqlite3_exec(store->db, on ? "PRAGMA query_only = 1" : "PRAGMA query_only = 0",
                              NULL, NULL, &msg),
                 SQLITE_OK, "%s", msg);
}

Test(scheduler, a_store_that_refuses_writes_pauses_the_job_until_it_takes_them_again)
{
    struct outcome ref;
    struct watch w = {0};
    int64_t id;

    use_db("reference.db");
    run_through(submit_ga_job, &ref);

    use_db("meshtune.db");
    w.hold_at = 3;
    start(1, 3);
    id = submit(job_params);
    watch(id, &w);
    run_until_cond(holding, &w.done);
    query_only(1); /* the held evaluation's result cannot be written */
    control_remove("hold");
    job_paused_id = (int)id;
    run_until_cond(job_paused, &w.done);
    cr_expect(strstr(paused_reason, "readonly") != NULL || strstr(paused_reason, "read-only"),
              "%s", paused_reason);
    cr_expect_eq(w.done, 0, "job.done while the store refuses writes");
    {
        json_t *row = job_row(id);
        cr_expect_str_eq(row_state(row), "running");
        json_decref(row);
    }
    cr_expect_eq(w.paused, 1, "watchers were not told of the pause");
    query_only(0);
    run_until(&w.done);
    cr_expect_eq(w.resumed, 1, "watchers were not told the job runs again");
    expect_same(&w, id, &ref);
    stop();
}

/* Two jobs of one int variable (four values), of different seeds: the first meshes every
 * value, the second finds them all in its history. */
static const char one_var_first[] = "{\"adapter\": \"fake\", " GEOMETRY ", \"variables\": [{"
                                    "\"name\": \"c\"}], " GA(0) ", \"seed\": 1}";
static const char one_var_second[] = "{\"adapter\": \"fake\", " GEOMETRY ", \"variables\": [{"
                                     "\"name\": \"c\"}], " GA(0) ", \"seed\": 2}";

/* Starts a scheduler with one worker and runs one_var_first to its end. */
static void run_one_var_first(void)
{
    struct watch w = {0};
    start(1, 3);
    watch(submit(one_var_first), &w);
    run_until(&w.done);
    cr_assert_str_eq(w.state, "done");
}

/* One int variable of four values: a first job meshes all of them, and a second job (another
 * seed, so another spec) learns them from the history before its first generation, which is
 * then made only of known parameter sets. It must complete at once, not wait for a tell that
 * never comes. */
Test(scheduler, a_first_generation_of_known_parameter_sets_completes_at_once, .timeout = 20)
{
    struct watch w2 = {0};
    size_t before;
    int64_t id;
    json_t *row;

    run_one_var_first();
    cr_assert_eq(evaluations_stored(), 4, "the first job meshed %lld of the 4 values",
                 (long long)evaluations_stored());
    before = requests();
    id = submit(one_var_second);
    /* Everything it asks for is in the store: it may well be over before submit returns. */
    if (sched_watch(sched, id, on_event, &w2, &(struct sched_watch *){NULL}) == 0)
        run_until(&w2.done);
    row = job_row(id);
    cr_expect_str_eq(row_state(row), "done", "%s: %s", json_string_value(json_object_get(row, "stop_reason")), json_string_value(json_object_get(row, "error")));
    cr_expect_eq(requests(), before, "meshed %zu: its best's mesh is the first job's, found in "
                 "the store", requests() - before);
    char *msh;
    size_t len;
    cr_expect_eq(store_job_best_mesh(store, id, &msh, &len, err, sizeof err), 0, "%s", err);
    free(msh);
    cr_expect_eq(json_integer_value(json_object_get(row, "observed")), 4);
    json_decref(row);
    stop();
}

/* The history clones a job records as its own evaluations (a first generation of parameter
 * sets known from an earlier job) count in its live "cached" as their rows do. */
Test(scheduler, history_clones_count_in_the_live_cached_counter)
{
    struct watch w2 = {0};
    long long meshed, cached;
    json_t *live;
    int64_t id;

    /* The first job stores no mesh, so the second meshes its best again at its end. */
    control_file("nomesh", "");
    run_one_var_first();
    control_remove("nomesh");
    control_file("hold", ""); /* the second job's last request, its best's mesh, waits */
    id = submit(one_var_second);
    run_until_cond(holding, NULL);
    live = sched_job_progress(sched, id);
    cr_assert_not_null(live, "the job ended before its best was meshed");
    rows_meshed_cached(id, &meshed, &cached);
    cr_expect_eq(cached, 4, "the reference and three observed values: %lld rows", cached);
    cr_expect_eq(json_integer_value(json_object_get(live, "cached")), cached, "live cached %lld",
                 (long long)json_integer_value(json_object_get(live, "cached")));
    cr_expect_eq(json_integer_value(json_object_get(live, "meshes")), meshed);
    json_decref(live);
    watch(id, &w2);
    control_remove("hold");
    run_until(&w2.done);
    cr_expect_str_eq(w2.state, "done");
    control_remove("holding");
    stop();
}

/* A generation that cannot be built (here: no memory for a study's grid) is the daemon's
 * failure, not the user's: the job fails and says why; it is not "cancelled". */
Test(scheduler, a_generation_that_cannot_be_built_fails_the_job_with_the_reason)
{
    json_t *row;
    int64_t id;
    start(1, 3);
    fail_calloc_bytes = 12 * sizeof(struct slot); /* the 4 x 3 grid of submit_study */
    id = submit_study();
    {
        struct watch w = {0};
        if (sched_watch(sched, id, on_event, &w, &(struct sched_watch *){NULL}) == 0)
            run_until(&w.done);
    }
    cr_expect_eq(fail_calloc_bytes, 0, "the grid's allocation was never made");
    row = job_row(id);
    cr_expect_str_eq(row_state(row), "failed");
    cr_expect_str_eq(json_string_value(json_object_get(row, "stop_reason")), "failed");
    cr_expect(json_is_string(json_object_get(row, "error")) &&
                  strstr(json_string_value(json_object_get(row, "error")), "internal error") &&
                  strstr(json_string_value(json_object_get(row, "error")), "out of memory"),
              "error: %s", json_string_value(json_object_get(row, "error")));
    json_decref(row);
    stop();
}

/* An SQLite authorizer that refuses one action on one table and nothing else (setting one
 * expires the store's prepared statements, which SQLite prepares again under it). */
struct denial {
    int action;        /* SQLITE_INSERT, SQLITE_READ, ... */
    const char *table;
};

static int deny_one(void *data, int action, const char *table, const char *b, const char *c,
                    const char *d)
{
    const struct denial *no = data;
    (void)b, (void)c, (void)d;
    return action == no->action && table && !strcmp(table, no->table) ? SQLITE_DENY
                                                                        : SQLITE_OK;
}

/* New trajectory rows refused. */
static struct denial deny_trajectory = {SQLITE_INSERT, "job_evals"};

/* The trajectory rows of a first generation's history clones are what a resumed job replays:
 * a store that refuses them pauses the job, and the rows are written once it takes them
 * again, not skipped. */
Test(scheduler, refused_rows_of_observed_clones_pause_the_job_and_are_written_later)
{
    struct watch w2 = {0};
    struct jobspec js;
    json_t *geometry, *row, *evals = NULL;
    char hash[65];
    int64_t id;

    run_one_var_first();

    /* The second job as the store holds it after a restart, run with writes refused. */
    js = make_spec(one_var_second);
    sha256_hex(js.geometry, js.geometry_len, hash);
    geometry = json_object_get(js.spec, "geometry");
    json_object_set_new(geometry, "sha256", json_string(hash));
    json_object_del(geometry, "content");
    cr_assert_eq(store_job_create(store, "default", 0, js.spec, hash, "fake", &id, err,
                                  sizeof err),
                 0, "%s", err);
    jobspec_free(&js);
    sqlite3_set_authorizer(store->db, deny_one, &deny_trajectory);
    cr_assert_eq(sched_resume(sched, err, sizeof err), 0, "%s", err);
    job_paused_id = (int)id;
    watch(id, &w2);
    /* Its first generation is built on the thread pool: the pause follows once it is. */
    run_loop(NULL, job_paused, &w2.done);
    cr_expect(strstr(paused_reason, "trajectory") != NULL, "%s", paused_reason);
    sqlite3_set_authorizer(store->db, NULL, NULL);
    run_until(&w2.done);
    cr_expect_eq(w2.resumed, 1, "a watcher of the paused job was not told it runs again");
    cr_expect_str_eq(w2.state, "done");
    /* The reference and the three other values, each a row, all found in the store. */
    cr_assert_eq(store_job_evals(store, id, &evals, err, sizeof err), 0, "%s", err);
    cr_expect_eq(json_array_size(evals), 4, "%zu rows", json_array_size(evals));
    json_decref(evals);
    row = job_row(id);
    cr_expect_eq(json_integer_value(json_object_get(row, "clones")), 4);
    json_decref(row);
    stop();
}

/* The store refuses writes from the last evaluation's report on: what is left is the job's
 * end (its last checkpoint, best mesh and final state). The job is paused, not done, and
 * clients hear "job.done" only once the end is committed. */
Test(scheduler, a_refused_final_write_pauses_the_job_and_done_follows_the_commit)
{
    struct outcome ref;
    struct watch w = {0};
    int64_t id;

    use_db("reference.db");
    run_through(submit_ga_job, &ref);
    cr_assert_gt(ref.progress, 1);

    use_db("meshtune.db");
    w.refuse_at = ref.progress;
    start(1, 3);
    id = submit(job_params);
    watch(id, &w);
    job_paused_id = (int)id;
    run_until_cond(job_paused, &w.done);
    cr_expect_eq(w.progress, ref.progress);
    cr_expect_eq(w.done, 0, "job.done while the store refuses writes");
    {
        json_t *row = job_row(id);
        cr_expect_str_eq(row_state(row), "running");
        json_decref(row);
    }
    cr_expect_eq(w.paused, 1, "watchers were not told of the pause");
    query_only(0);
    run_until(&w.done);
    cr_expect_eq(w.resumed, 1, "watchers were not told the job runs again");
    expect_same(&w, id, &ref);
    stop();
}

/* Stored geometries cannot be read. */
static struct denial deny_geometry_reads = {SQLITE_READ, "geometries"};

/* A restart that cannot read a job's geometry from the store right now (a failing disk, a
 * lock) is an accident: the job resumes paused and goes on once the store answers, it is not
 * failed for good as if its geometry were gone. */
Test(scheduler, a_geometry_the_store_cannot_read_at_resume_pauses_the_job)
{
    struct watch w = {0}, w2 = {0};
    char path[300];
    int64_t id;

    control_file("hold", "");
    start(1, 3);
    id = submit(job_params);
    watch(id, &w);
    run_until_cond(holding, &w.done);
    stop();
    control_remove("hold");
    control_remove("holding");
    /* The daemon's copy of the geometry went too: only the store has it. */
    snprintf(path, sizeof path, "rm -f %s/geometries/*", state_dir);
    cr_assert_eq(system(path), 0);

    start(1, 3);
    sqlite3_set_authorizer(store->db, deny_one, &deny_geometry_reads);
    cr_assert_eq(sched_resume(sched, err, sizeof err), 0, "%s", err);
    job_paused_id = (int)id;
    cr_assert(job_paused(), "the job did not resume paused");
    cr_expect(strstr(paused_reason, "geometry") != NULL, "%s", paused_reason);
    {
        json_t *row = job_row(id);
        cr_expect_str_eq(row_state(row), "running");
        json_decref(row);
    }
    watch(id, &w2);
    sqlite3_set_authorizer(store->db, NULL, NULL);
    run_until(&w2.done);
    cr_expect_eq(w2.resumed, 1, "a watcher of the paused job was not told it runs again");
    cr_expect_str_eq(w2.state, "done");
    cr_expect_str_eq(w2.stored_state, "done");
    stop();
}

/* ---- breeding off the loop (daemon/sched_breed.c) ---- */

/* The default preset: each later generation is picked by a Gaussian process fitted to every
 * evaluation so far, the breed the thread pool takes off the loop. */
static const char guided_params[] = "{\"adapter\": \"fake\", " GEOMETRY ", " VARIABLES ", "
                                    "\"ga\": {\"preset\": \"guided\", \"overrides\": "
                                    "{\"max_iterations\": 26}}, \"seed\": 7}";

static int64_t submit_guided(void)
{
    return submit(guided_params);
}

/* What a guided job did, in full: its trajectory, best, end, and every checkpoint it wrote. */
struct course_run {
    struct outcome o;
    char *checkpoints;
};

static void run_guided(struct course_run *r)
{
    struct watch w = {0};
    start(1, 3);
    w.id = submit_guided();
    w.track_checkpoints = 1;
    watch(w.id, &w);
    run_until(&w.done);
    snprintf(r->o.state, sizeof r->o.state, "%s", w.state);
    snprintf(r->o.stop_reason, sizeof r->o.stop_reason, "%s", w.stop_reason);
    r->o.best_score = w.best_score;
    r->o.trajectory = trajectory(w.id);
    r->o.progress = w.progress;
    r->checkpoints = w.checkpoints;
    free(w.last_checkpoint);
    stop();
}

/* Same spec, same seed: the job bred on the thread pool meshes the same candidates, finds the
 * same best and writes the same checkpoints, byte for byte, as the job bred inside the tell. */
Test(scheduler, a_guided_job_bred_off_the_loop_takes_the_inline_course)
{
    struct course_run in = {0}, off = {0};
    use_db("inline.db");
    breed_inline = 1;
    run_guided(&in);
    control_remove("requests");
    use_db("meshtune.db");
    breed_inline = 0;
    run_guided(&off);
    cr_assert_str_eq(in.o.state, "done");
    cr_expect_str_eq(off.o.state, in.o.state);
    cr_expect_str_eq(off.o.stop_reason, in.o.stop_reason);
    cr_expect_eq(memcmp(&off.o.best_score, &in.o.best_score, sizeof(double)), 0, "%.17g vs %.17g",
                 off.o.best_score, in.o.best_score);
    cr_expect_str_eq(off.o.trajectory, in.o.trajectory);
    cr_expect_eq(off.o.progress, in.o.progress);
    cr_assert_not_null(in.checkpoints);
    cr_expect_gt(strlen(in.checkpoints), 0);
    cr_expect_str_eq(off.checkpoints, in.checkpoints, "the checkpoints differ");
    free(in.o.trajectory);
    free(off.o.trajectory);
    free(in.checkpoints);
    free(off.checkpoints);
}

/* A breed held on the thread pool: breed_hook blocks the `nth` breed of job `job` (the first
 * is generation 1's, the second the first one a tell completed) until released. */
static struct {
    int64_t job;
    int nth;
    atomic_int calls, state; /* state: 1 held, 2 released */
    uv_sem_t release;
} held;

static void hold_breed(int64_t job, void *data)
{
    (void)data;
    if (job != held.job || atomic_fetch_add(&held.calls, 1) + 1 != held.nth)
        return;
    atomic_store(&held.state, 1);
    uv_sem_wait(&held.release);
    atomic_store(&held.state, 2);
}

static void hold_setup(int64_t job, int nth)
{
    held.job = job;
    held.nth = nth;
    atomic_store(&held.calls, 0);
    atomic_store(&held.state, 0);
    cr_assert_eq(uv_sem_init(&held.release, 0), 0);
    breed_hook = hold_breed;
}

static int breed_held(void)
{
    return atomic_load(&held.state) == 1;
}

/* A scheduler on `workers` workers with a guided job (the first: id 1) watched by w, the loop
 * run until the job's first breed at a generation boundary is held. */
static void start_held(unsigned workers, struct watch *w)
{
    hold_setup(1, 2);
    start(workers, 3);
    w->id = submit_guided();
    cr_assert_eq(w->id, 1);
    watch(w->id, w);
    run_loop(NULL, breed_held, &w->done);
}

/* The scheduler's own record of job `id` (sched_int.h). */
static struct sched_job *job_of(int64_t id)
{
    struct sched_job *j;
    for (j = sched->jobs; j && j->id != id; j = j->next)
        ;
    cr_assert_not_null(j, "job %lld is not in the scheduler", (long long)id);
    return j;
}

/* Runs the loop for `ms` milliseconds: a timer on the loop must fire meanwhile. */
static void on_ms(uv_timer_t *t)
{
    *(int *)t->data = 1;
}

static void run_for(unsigned ms)
{
    uv_timer_t t;
    int fired = 0;
    uv_timer_init(&loop, &t);
    t.data = &fired;
    uv_timer_start(&t, on_ms, ms, 0);
    run_until(&fired);
    uv_close((uv_handle_t *)&t, NULL);
    uv_run(&loop, UV_RUN_NOWAIT);
}

/* libuv's thread pool with one thread, occupied by a work item until `blocker_release` is
 * posted: whatever the scheduler queues waits behind it. */
static uv_sem_t blocker_release;
static uv_work_t blocker;
static int blocker_done;

static void block_work(uv_work_t *r)
{
    (void)r;
    uv_sem_wait(&blocker_release);
}

static void block_done(uv_work_t *r, int status)
{
    (void)r, (void)status;
    blocker_done = 1;
}

static int64_t blocked_job;
/* Generation 1 of blocked_job is over (every slot told, none loaded for generation 2). */
static int generation_one_told(void)
{
    struct sched_job *j;
    for (j = sched->jobs; j && j->id != blocked_job; j = j->next)
        ;
    return j && !j->finished && j->slots_generation == 1 && j->nslots == 0;
}

/* While the thread pool cannot breed, the job waits between generations and the loop goes on
 * serving: job.get shows generation 1 complete, consistently, and generation 2 is neither
 * bred nor dispatched until the pool is free. Bred inside the tell (the inline breed), the job
 * went on to generation 2 at once and the wait below never comes. The course is the unheld
 * one. */
Test(scheduler, the_loop_serves_while_a_generation_waits_to_be_bred)
{
    struct course_run ref = {0};
    struct watch w = {0};
    json_t *a, *b;
    size_t before;

    /* One thread, before anything in this process uses the pool (libuv sizes it once). */
    cr_assert_eq(setenv("UV_THREADPOOL_SIZE", "1", 1), 0);
    use_db("reference.db");
    run_guided(&ref);
    control_remove("requests");
    use_db("meshtune.db");

    cr_assert_eq(uv_sem_init(&blocker_release, 0), 0);
    control_file("hold", ""); /* generation 1's first mesh waits: the pool is blocked first */
    start(1, 3);
    blocked_job = w.id = submit_guided();
    watch(w.id, &w);
    run_until_cond(holding, &w.done);
    cr_assert_eq(job_of(w.id)->slots_generation, 1);
    cr_assert_eq(uv_queue_work(&loop, &blocker, block_work, block_done), 0);
    control_remove("hold");
    run_loop(NULL, generation_one_told, &w.done);

    before = requests();
    a = sched_job_progress(sched, w.id);
    run_for(30); /* the loop's timers fire: it is not stuck in a breed */
    b = sched_job_progress(sched, w.id);
    cr_assert(a && b);
    cr_expect_eq(json_integer_value(json_object_get(a, "generation")), 1);
    cr_expect_eq(json_integer_value(json_object_get(b, "generation")), 1);
    cr_expect_eq(json_integer_value(json_object_get(a, "evaluations")),
                 json_integer_value(json_object_get(b, "evaluations")));
    cr_expect_eq(json_integer_value(json_object_get(a, "clones")),
                 json_integer_value(json_object_get(b, "clones")));
    cr_expect_str_eq(json_string_value(json_object_get(b, "state")), "running");
    cr_expect_eq(requests(), before, "generation 2 was dispatched while it could not be bred");
    cr_expect_eq(w.done, 0);
    json_decref(a);
    json_decref(b);

    uv_sem_post(&blocker_release);
    run_until(&w.done);
    cr_assert(blocker_done);
    {
        char *traj = trajectory(w.id);
        cr_expect_str_eq(w.state, ref.o.state);
        cr_expect_eq(w.best_score, ref.o.best_score);
        cr_expect_str_eq(traj, ref.o.trajectory);
        free(traj);
    }
    stop();
    control_remove("holding");
    uv_sem_destroy(&blocker_release);
    free(ref.o.trajectory);
    free(ref.checkpoints);
}

/* Counters read while the breed runs (job.get, an area's sums) are the completed generation's,
 * the same at every read: they come from what was cached as the breed began, not from the GA
 * the thread is building. */
Test(scheduler, job_get_during_a_breed_reads_the_state_before_it)
{
    struct watch w = {0};
    json_t *a, *b;
    start_held(1, &w);
    cr_assert(job_of(w.id)->breeding);
    a = sched_job_progress(sched, w.id);
    run_for(20);
    b = sched_job_progress(sched, w.id);
    cr_assert(a && b);
    json_object_del(a, "elapsed_s");
    json_object_del(b, "elapsed_s");
    cr_expect(json_equal(a, b), "job.get moved during the breed");
    cr_expect_eq(json_integer_value(json_object_get(a, "generation")), 1);
    cr_expect_eq(json_integer_value(json_object_get(a, "inflight")), 0);
    json_decref(a);
    json_decref(b);
    uv_sem_post(&held.release);
    run_until(&w.done);
    cr_expect_str_eq(w.state, "done");
    stop();
    uv_sem_destroy(&held.release);
}

/* A cancel during the breed: the job ends cancelled once the work is back, and its last
 * checkpoint holds the bred generation. */
Test(scheduler, a_job_cancelled_during_its_breed_ends_once_the_breed_returns)
{
    struct watch w = {0};
    json_t *row = NULL;
    start_held(1, &w);
    cr_assert_eq(sched_cancel(sched, w.id, err, sizeof err), 0, "%s", err);
    run_for(20);
    cr_expect_eq(w.done, 0, "the job ended under its breed");
    cr_expect(job_of(w.id)->breeding);
    uv_sem_post(&held.release);
    run_until(&w.done);
    cr_expect_str_eq(w.state, "cancelled");
    cr_expect_str_eq(w.stored_state, "cancelled");
    cr_assert_eq(store_job_get(store, w.id, &row, err, sizeof err), 0, "%s", err);
    cr_expect_eq(json_integer_value(json_object_get(row, "generation")), 2);
    cr_expect(json_is_object(json_object_get(row, "checkpoint")));
    json_decref(row);
    stop();
    uv_sem_destroy(&held.release);
}

static int two_breeds(void)
{
    return sched->breeding == 2 && breed_held();
}

/* Shutdown with one breed running (held) and one queued behind it (one thread): closing waits
 * for the running one, which is checkpointed when it returns, and cancels the queued one (its
 * job, which had no checkpoint yet, resumes from the start). Both jobs resume and end as if
 * never stopped. */
Test(scheduler, shutdown_during_breeds_waits_for_them_and_resume_takes_the_same_course)
{
    struct course_run ref = {0};
    struct watch w1 = {0}, w2 = {0}, r1 = {0}, r2 = {0};
    char *traj;

    /* One thread, before anything in this process uses the pool (libuv sizes it once). */
    cr_assert_eq(setenv("UV_THREADPOOL_SIZE", "1", 1), 0);
    use_db("reference.db");
    run_guided(&ref);
    control_remove("requests");
    use_db("meshtune.db");

    start_held(2, &w1);
    /* The same spec again, its own job: its first generation waits behind the held breed. */
    w2.id = submit_guided();
    watch(w2.id, &w2);
    run_loop(NULL, two_breeds, &w2.done);
    cr_assert(job_of(w2.id)->breeding);

    sched_close(sched, on_sched_closed, &sched_closed);
    pool_close(&pool, on_pool_closed);
    run_for(20);
    cr_expect_eq(sched_closed, 0, "the scheduler was freed under a running breed");
    uv_sem_post(&held.release);
    run_until(&sched_closed);
    run_until(&pool_closed);
    cr_expect_eq(w1.done + w2.done, 0);
    {
        /* The running breed was checkpointed bred; the queued one never ran. */
        json_t *row = NULL;
        cr_assert_eq(store_job_get(store, w1.id, &row, err, sizeof err), 0, "%s", err);
        cr_expect_eq(json_integer_value(json_object_get(row, "generation")), 2);
        json_decref(row);
        cr_assert_eq(store_job_get(store, w2.id, &row, err, sizeof err), 0, "%s", err);
        cr_expect(json_is_null(json_object_get(row, "checkpoint")), "the queued breed ran");
        json_decref(row);
    }
    store_close(store);

    breed_hook = NULL;
    start(2, 3);
    cr_assert_eq(sched_resume(sched, err, sizeof err), 0, "%s", err);
    watch(w1.id, &r1);
    watch(w2.id, &r2);
    run_until(&r1.done);
    run_until(&r2.done);
    traj = trajectory(w1.id);
    cr_expect_str_eq(r1.state, "done");
    cr_expect_eq(r1.best_score, ref.o.best_score);
    cr_expect_str_eq(traj, ref.o.trajectory);
    free(traj);
    traj = trajectory(w2.id);
    cr_expect_str_eq(r2.state, "done");
    cr_expect_eq(r2.best_score, ref.o.best_score);
    cr_expect_str_eq(traj, ref.o.trajectory);
    free(traj);
    stop();
    uv_sem_destroy(&held.release);
    free(ref.o.trajectory);
    free(ref.checkpoints);
}

/* ---- start designs (sched_history.c) ---- */

/* The fake adapter's describe with start designs, as a worker gives them. */
static const char describe_starts_json[] =
    "{\"version\": \"1.0\", \"limits\": {\"timeout_ms\": 600000}, \"formats\": [\"geo\"],"
    " \"parameters\": ["
    " {\"name\": \"a\", \"type\": \"real\", \"min\": 0, \"max\": 2, \"default\": 1,"
    "  \"meaning\": \"\"},"
    " {\"name\": \"b\", \"type\": \"real\", \"min\": 0, \"max\": 2, \"default\": 1,"
    "  \"meaning\": \"\"},"
    " {\"name\": \"c\", \"type\": \"int\", \"min\": 0, \"max\": 3, \"default\": 1,"
    "  \"meaning\": \"\"}],"
    " \"starts\": [{\"a\": 0.25, \"b\": 1.75, \"c\": 3}, {\"a\": 1.5}]}";

/* Submits params validated against describe_starts_json. 0, or the scheduler's error. */
static int submit_described(const char *params_json, int64_t *id)
{
    json_t *params = json_loads(params_json, 0, NULL), *adapters;
    struct jobspec_limits lim = {0};
    struct rpc_error e = {0};
    struct jobspec js;
    int rc;
    cr_assert_not_null(params, "%s", params_json);
    adapters = json_pack("{s:o}", "fake", json_loads(describe_starts_json, 0, NULL));
    cr_assert_eq(jobspec_validate(params, adapters, &lim, &js, &e), 0, "%s", e.message);
    json_decref(params);
    json_decref(adapters);
    rc = sched_submit(sched, js.spec, js.geometry, js.geometry_len, id, err, sizeof err);
    jobspec_free(&js);
    return rc;
}

/* Generations 0 (the reference) and 1 of job `id` as the store holds them, in seq order:
 * "generation:a,b,c;" per row, a clone's marked "=" (a new string). */
static char *generation_one(int64_t id)
{
    json_t *evals = NULL, *e;
    size_t i, n = 0;
    char *out = calloc(4096, 1);
    cr_assert_not_null(out);
    cr_assert_eq(store_job_evals(store, id, &evals, err, sizeof err), 0, "%s", err);
    json_array_foreach(evals, i, e) {
        const json_t *p = json_object_get(e, "params");
        json_int_t g = json_integer_value(json_object_get(e, "generation"));
        if (g > 1 || n > 3900)
            continue;
        n += (size_t)snprintf(out + n, 4096 - n, "%d:%s%g,%g,%g;", (int)g,
                              json_is_true(json_object_get(e, "clone")) ? "=" : "",
                              json_number_value(json_object_get(p, "a")),
                              json_number_value(json_object_get(p, "b")),
                              json_number_value(json_object_get(p, "c")));
    }
    json_decref(evals);
    return out;
}

/* Runs params (validated against describe_starts_json) to its end, on a database of its own
 * (nothing learnt from another run); generation_one of it. */
static char *run_described(const char *db, const char *params_json)
{
    struct watch w = {0};
    int64_t id = 0;
    char *g;
    use_db(db);
    start(1, 3);
    cr_assert_eq(submit_described(params_json, &id), 0, "%s", err);
    watch(id, &w);
    run_until(&w.done);
    cr_expect_str_eq(w.state, "done", "%s", w.error);
    g = generation_one(id);
    stop();
    return g;
}

/* How many rows of generation_one's text are generation 1's. */
static size_t rows_of_one(const char *g)
{
    size_t n = 0;
    for (const char *p = g; (p = strstr(p, "1:")) != NULL; p += 2)
        n += p == g || p[-1] == ';';
    return n;
}

/* a narrowed, b whole, c fixed (at its default) */
#define STARTS_VARIABLES "\"variables\": [{\"name\": \"a\", \"min\": 0.5, \"max\": 1.5}," \
    " {\"name\": \"b\"}]"
#define STARTS_GA(preset, n) "\"ga\": {\"preset\": \"" preset "\", \"overrides\": "            \
    "{\"initial_population\": " #n ", \"population\": 2, \"max_iterations\": " #n "}}"

/* The defaults (the reference, which is also generation 1's seeded individual and meshed
 * once), then each start in order, mapped into the job's space: c is fixed, so a start's c
 * is ignored; a is clamped into 0.5..1.5; an unset variable takes its default. A start equal
 * to the defaults or to an earlier start is left out, so generation 1 still holds six
 * distinct designs, none a clone. */
Test(scheduler, generation_one_is_the_defaults_then_the_starts_in_order)
{
    char *g = run_described("given.db", "{\"adapter\": \"fake\", " GEOMETRY ", "
                            STARTS_VARIABLES ", " STARTS_GA("guided", 6) ", \"starts\": [{\"a\": 0.75, \"b\": 1.5,"
                            " \"c\": 2}, {\"a\": 1, \"b\": 1, \"c\": 3}, {\"a\": 0.75,"
                            " \"b\": 1.5}, {\"b\": 0.25}, {\"a\": 1.9, \"c\": 3}]}");
    static const char want[] = "0:1,1,1;1:0.75,1.5,1;1:1,0.25,1;1:1.5,1,1;";
    cr_expect(!strncmp(g, want, strlen(want)), "generation 1: %s", g);
    cr_expect_eq(rows_of_one(g), 5, "generation 1: %s", g); /* six, the defaults in 0 */
    cr_expect_null(strchr(g, '='), "a clone in generation 1: %s", g);
    free(g);
}

/* The adapter's starts: a guided job tries them until generation 1 is full, and a full one is
 * no reason to refuse the job; a paper preset gets none. */
Test(scheduler, the_adapters_starts_fill_generation_one_only_for_guided_jobs)
{
    char *g = run_described("full.db", "{\"adapter\": \"fake\", " GEOMETRY ", "
                            STARTS_VARIABLES ", " STARTS_GA("guided", 2) "}");
    cr_expect_str_eq(g, "0:1,1,1;1:0.5,1.75,1;");
    free(g);
    g = run_described("guided.db", "{\"adapter\": \"fake\", " GEOMETRY ", " STARTS_VARIABLES
                      ", " STARTS_GA("guided", 4) "}");
    cr_expect(!strncmp(g, "0:1,1,1;1:0.5,1.75,1;1:1.5,1,1;", 31), "guided: %s", g);
    free(g);
    g = run_described("fast.db", "{\"adapter\": \"fake\", " GEOMETRY ", " STARTS_VARIABLES
                      ", " STARTS_GA("fast", 4) "}");
    cr_expect_eq(rows_of_one(g), 3, "fast: %s", g);
    cr_expect_null(strstr(g, "1:0.5,1.75,1;"), "fast: %s", g);
    cr_expect_null(strstr(g, "1:1.5,1,1;"), "fast: %s", g);
    free(g);
}

static int64_t submit_guided_with_starts(void)
{
    int64_t id = 0;
    cr_assert_eq(submit_described("{\"adapter\": \"fake\", " GEOMETRY ", " STARTS_VARIABLES ", "
                                  "\"ga\": {\"preset\": \"guided\", \"overrides\": "
                                  "{\"initial_population\": 6, \"population\": 4, "
                                  "\"max_iterations\": 14}}, \"seed\": 7}",
                                  &id),
                 0, "%s", err);
    return id;
}

/* The store as a job killed in generation 1 leaves it: no checkpoint yet (a shutdown writes
 * one; SIGKILL does not). */
static void drop_the_checkpoint(int64_t id)
{
    struct store *s;
    sqlite3_stmt *st;
    cr_assert_eq(store_open(db_path, &s, err, sizeof err), 0, "%s", err);
    cr_assert_eq(sqlite3_prepare_v2(s->db, "UPDATE jobs SET checkpoint = NULL, generation = 0, "
                                    "checkpoint_history = 0 WHERE id = ?1", -1, &st, NULL),
                 SQLITE_OK);
    sqlite3_bind_int64(st, 1, id);
    cr_assert_eq(sqlite3_step(st), SQLITE_DONE);
    cr_assert_eq(sqlite3_changes(s->db), 1);
    sqlite3_finalize(st);
    cr_assert_eq(sqlite3_exec(s->db, "DELETE FROM job_ga_history", NULL, NULL, NULL), SQLITE_OK);
    store_close(s);
}

/* Stopped in generation 1 before any checkpoint, the job is rebuilt from its spec: the same
 * starts seeded in the same places, so it ends as the job never interrupted. */
Test(scheduler, a_job_resumed_before_its_first_checkpoint_seeds_the_same_starts)
{
    struct outcome ref;
    struct watch w2 = {0};
    int64_t id;

    reference_run(submit_guided_with_starts, &ref);
    id = run_interrupted_then(submit_guided_with_starts, 1, 3, drop_the_checkpoint, &w2);
    expect_same(&w2, id, &ref);
    char *g = generation_one(id);
    cr_expect(!strncmp(g, "0:1,1,1;1:0.5,1.75,1;1:1.5,1,1;", 31), "%s", g);
    free(g);
    stop();
}
