/* bench_checkpoint.c: what a job's checkpoint costs the daemon's loop as the job grows. A GA
 * (the fast preset, a large budget, no convergence stop) runs 200 generations on a synthetic
 * objective, and after every generation its state is checkpointed into a real store in a
 * temporary directory twice, for two jobs: as the whole state (ga_to_json, the history inline,
 * as checkpoints were written before schema version 6) and as daemon/sched_eval.c writes it
 * now (ga_to_json_head and the history entries new since the last one, as rows). Printed at
 * generations 10 and 200: the bytes each checkpoint wrote (the row's GA state and the entries'
 * JSON) and the time it took (serializing, encoding and the commit, mean of the five
 * generations up to it), and the time of one write to the job row then (store_job_set_state:
 * SQLite rewrites the whole row, the checkpoint column included, at every such write, and the
 * store writes the row at every evaluation) and of job.get's read of it (store_job_summary,
 * which leaves the checkpoint out but reads columns stored after it). Run from anywhere; the machine is shared, so the
 * figures are of this run only.
 *
 * Measured in two runs (2 cores, load average 5.1 and 5.1): the whole state 29,938 bytes and
 * 0.87 / 0.61 ms at generation 10, 443,666 bytes and 19.9 / 11.7 ms at generation 200 (4,000
 * history entries), a job-row write 0.27 / 0.20 then 2.0 / 0.56 ms; the head and the new
 * entries 10,292 bytes and 0.28 / 0.28 ms at 10, 10,333 bytes and 0.29 / 0.30 ms at 200, a
 * job-row write 0.11 / 0.07 then 0.05 / 0.05 ms. A third run (load 7.7) with job.get's read:
 * the whole state 0.59 and 16.2 ms, a job-row write 4.8 (one outlier in five) and 1.6 ms, the
 * read 0.024 and 0.029 ms; the head and new entries 0.30 and 0.31 ms, a write 0.11 and
 * 0.05 ms, the read 0.014 and 0.015 ms.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../daemon/sched_int.h"
#include "../daemon/store.h"
#include "../ga/ga.h"
#include "../util/sha256.h"
#include "bench_clock.h"
#include "bench_objective.h"
#include "bench_result.h"


#define GENERATIONS 200
#define WINDOW 5 /* generations averaged up to each measured one */

struct way {
    const char *name;
    int64_t job;
    size_t saved, changes_saved; /* the incremental way: what the store holds */
    size_t bytes[GENERATIONS + 1];
    double ms[GENERATIONS + 1], row_ms[GENERATIONS + 1], get_ms[GENERATIONS + 1];
};

static size_t text_bytes(const json_t *v)
{
    char *t = json_dumps(v, JSON_COMPACT);
    size_t n = t ? strlen(t) : 0;
    free(t);
    return n;
}

static void fail(const char *what, const char *err)
{
    fprintf(stderr, "bench_checkpoint: %s: %s\n", what, err);
    exit(1);
}

/* One checkpoint of ga for way w (incremental: the head and the delta) at generation g. */
static void checkpoint(struct store *s, struct way *w, int incremental, struct ga *ga,
                       unsigned g)
{
    char err[512];
    double t0 = bench_now();
    json_t *state = incremental ? ga_to_json_head(ga) : ga_to_json(ga);
    struct store_history h = {0, NULL, NULL, NULL};
    int64_t *seqs = NULL;
    int rc;
    if (!state || (incremental && sched_history_delta(ga, w->saved, w->changes_saved, &h,
                                                      &seqs) != 0))
        fail("checkpoint", "out of memory");
    rc = store_job_checkpoint_history(s, w->job, (int)g, state, incremental ? &h : NULL, 0, NAN,
                                      err, sizeof err);
    w->ms[g] = (bench_now() - t0) * 1e3;
    if (rc != 0)
        fail("checkpoint", err);
    w->bytes[g] = text_bytes(state) + (h.appended ? text_bytes(h.appended) : 0) +
                  (h.changed ? text_bytes(h.changed) : 0);
    if (incremental) {
        w->saved = ga_history_length(ga);
        ga_history_changes(ga, &w->changes_saved);
    }
    sched_history_delta_free(&h, seqs);
    json_decref(state);
    t0 = bench_now();
    if (store_job_set_state(s, w->job, "running", NULL, NULL, err, sizeof err) != 0)
        fail("job row", err);
    w->row_ms[g] = (bench_now() - t0) * 1e3;
    t0 = bench_now();
    if (store_job_summary(s, w->job, &state, err, sizeof err) != 0)
        fail("job summary", err);
    w->get_ms[g] = (bench_now() - t0) * 1e3;
    json_decref(state);
}

/* Tells the current generation's candidates one at a time (asking again after each tell:
 * the tell that completes the generation breeds the next one). */
static void tell_generation(struct ga *ga)
{
    const struct ga_candidate *c;
    struct ga_stats st;
    size_t n, i;
    ga_ask(ga, &c, &n);
    ga_stats(ga, &st);
    for (unsigned g = st.generation; st.generation == g && n > 0; ga_stats(ga, &st)) {
        for (i = 0; i < n && (c[i].clone || c[i].told); i++)
            ;
        if (i == n)
            break;
        ga_tell(ga, i, bench_objective(c[i].values), 0, 0, NULL, 0);
        ga_ask(ga, &c, &n);
    }
}

static double mean_to(const double *v, unsigned g)
{
    double sum = 0;
    for (unsigned k = g - WINDOW + 1; k <= g; k++)
        sum += v[k];
    return sum / WINDOW;
}

int main(void)
{
    char dir[] = "/tmp/bench_checkpoint.XXXXXX", path[128], err[512], hash[65];
    static const char geometry[] = "Point(1) = {0, 0, 0};\n";
    static struct way ways[2] = {{.name = "whole state"}, {.name = "head + new entries"}};
        struct ga_config cfg;
    struct store *s;
    struct ga *ga;
    json_t *spec = json_pack("{s:s}", "adapter", "bench");

    if (!mkdtemp(dir))
        fail("mkdtemp", dir);
    snprintf(path, sizeof path, "%s/meshtune.db", dir);
    if (store_open(path, &s, err, sizeof err) != 0)
        fail("store_open", err);
    sha256_hex(geometry, strlen(geometry), hash);
    if (store_geometry_put(s, hash, "geo", geometry, strlen(geometry), err, sizeof err) != 0)
        fail("geometry", err);
    for (int w = 0; w < 2; w++)
        if (store_job_create(s, "bench", 0, spec, hash, "bench", &ways[w].job, err,
                             sizeof err) != 0)
            fail("job", err);
    json_decref(spec);

    ga_config_preset("fast", &cfg);
    cfg.initial_population = 20;
    cfg.population = 20;
    cfg.max_generations = GENERATIONS + 1;
    cfg.max_iterations = 0;
    cfg.converge_n = 0;
    cfg.clone_retries = 50;
    ga = ga_new(&bench_space, &cfg, 5, err, sizeof err);
    if (!ga)
        fail("ga_new", err);
    for (unsigned g = 1; g <= GENERATIONS; g++) {
        tell_generation(ga);
        for (int w = 0; w < 2; w++)
            checkpoint(s, &ways[w], w, ga, g);
    }
    printf("checkpoint after each of %u generations (fast preset, 20 a generation; %zu history "
           "entries at the end):\n", GENERATIONS, ga_history_length(ga));
    for (int w = 0; w < 2; w++)
        for (unsigned g = 10; g <= GENERATIONS; g += GENERATIONS - 10)
            printf("  %-20s generation %3u: %8zu bytes, %.3f ms; then a job-row write %.3f ms,"
                   " a job.get's read %.3f ms\n",
                   ways[w].name, g, ways[w].bytes[g], mean_to(ways[w].ms, g),
                   mean_to(ways[w].row_ms, g), mean_to(ways[w].get_ms, g));
    bench_result("checkpoint bytes at generation 200 / at 10", "<= 1.5",
                 (double)ways[1].bytes[GENERATIONS] <= 1.5 * (double)ways[1].bytes[10]
                     ? BENCH_MET
                     : BENCH_MISSED,
                 "%.2f (whole state: %.2f)",
                 (double)ways[1].bytes[GENERATIONS] / (double)ways[1].bytes[10],
                 (double)ways[0].bytes[GENERATIONS] / (double)ways[0].bytes[10]);
    bench_result("checkpoint ms at generation 200", NULL, BENCH_INFO, "%.3f ms (whole state: %.3f)",
                 mean_to(ways[1].ms, GENERATIONS), mean_to(ways[0].ms, GENERATIONS));
    ga_free(ga);
    store_close(s);
    snprintf(path, sizeof path, "rm -rf '%s'", dir);
    if (system(path) != 0)
        fprintf(stderr, "bench_checkpoint: could not remove %s\n", dir);
    return 0;
}
