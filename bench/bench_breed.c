/* bench_breed.c: what breeding a generation costs the daemon's event loop, bred inside the
 * tell as the GA does by itself, or on libuv's thread pool as daemon/sched_breed.c does. A
 * guided GA (the default preset, 90 evaluations of a synthetic objective) runs on a libuv loop
 * beside a 1 ms timer that stands for everything else the daemon serves; each generation is
 * "meshed" for 3 ms (a timer: the loop idles, as while workers mesh), told on the loop, and
 * then bred either inline or with uv_queue_work. Printed per placement and
 * ranking: the time the breeding took on the loop per generation (mean and worst: inline the
 * breed itself, off the loop the uv_queue_work call and the after-work callback) and how late
 * the timer came at worst. Also the paper's fast preset, whose breed is microseconds. Run from
 * anywhere; the machine is shared, so the figures are of this run only.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <uv.h>

#include "../ga/ga.h"
#include "../util/batch.h"
#include "bench_objective.h"
#include "bench_result.h"


struct run {
    uv_loop_t loop;
    uv_timer_t tick, mesh; /* mesh: the generation's evaluations, in the workers' hands */
    uv_work_t work;
    struct ga *ga;
    int off_loop, done;
    uint64_t last_tick, worst_late;
    uint64_t on_loop, worst_on_loop; /* ns of breeding on the loop, in all / in one generation */
    unsigned generations;
};

static void on_tick(uv_timer_t *t)
{
    struct run *r = t->data;
    uint64_t now = uv_hrtime();
    if (r->last_tick && now - r->last_tick > 1000000 && now - r->last_tick - 1000000 > r->worst_late)
        r->worst_late = now - r->last_tick - 1000000;
    r->last_tick = now;
}

static void account(struct run *r, uint64_t ns)
{
    r->on_loop += ns;
    if (ns > r->worst_on_loop)
        r->worst_on_loop = ns;
}

static void generation(struct run *r);

/* As daemon/sched_breed.c's thread: batch priority, then the breed. */
static void breed_work(uv_work_t *w)
{
    struct run *r = w->data;
    batch_thread_enter();
    (void)ga_breed_next(r->ga);
}

/* The generation is bred: its evaluations take MESH_MS in the workers, the loop idles. */
#define MESH_MS 3

static void on_meshed(uv_timer_t *t)
{
    generation(t->data);
}

static void breed_done(uv_work_t *w, int status)
{
    struct run *r = w->data;
    (void)status;
    uv_timer_start(&r->mesh, on_meshed, MESH_MS, 0);
}

/* Breeds what is due, inline or on the pool, and counts what it cost the loop. */
static void breed(struct run *r)
{
    uint64_t t0 = uv_hrtime();
    if (!r->off_loop) {
        (void)ga_breed_next(r->ga);
        account(r, uv_hrtime() - t0);
        uv_timer_start(&r->mesh, on_meshed, MESH_MS, 0);
        return;
    }
    r->work.data = r;
    if (uv_queue_work(&r->loop, &r->work, breed_work, breed_done) != 0) {
        fprintf(stderr, "bench_breed: uv_queue_work failed\n");
        exit(1);
    }
    account(r, uv_hrtime() - t0);
}

/* Tells the current generation on the loop, then has the next one bred. */
static void generation(struct run *r)
{
    const struct ga_candidate *c;
    size_t n;
    char err[256];
    if (ga_done(r->ga) != GA_RUNNING) {
        r->done = 1;
        uv_timer_stop(&r->tick);
        return;
    }
    if (!ga_breed_due(r->ga)) {
        ga_ask(r->ga, &c, &n);
        for (size_t i = 0; i < n; i++)
            if (c[i].clone == GA_CLONE_NONE &&
                ga_tell(r->ga, i, bench_objective(c[i].values), 0, 0, err, sizeof err) != 0) {
                fprintf(stderr, "bench_breed: %s\n", err);
                exit(1);
            }
        r->generations++;
    }
    breed(r);
}

static void run_one(const char *label, const char *preset, int parzen, int off_loop,
                    uint64_t seed)
{
        struct ga_config cfg;
    struct run r;
    char err[256], name[128];
    memset(&r, 0, sizeof r);
    ga_config_preset(preset, &cfg);
    if (parzen)
        cfg.surrogate = GA_SURROGATE_PARZEN;
    r.ga = ga_new(&bench_space, &cfg, seed, err, sizeof err);
    if (!r.ga) {
        fprintf(stderr, "bench_breed: %s\n", err);
        exit(1);
    }
    ga_defer_breeding(r.ga, 1);
    r.off_loop = off_loop;
    uv_loop_init(&r.loop);
    uv_timer_init(&r.loop, &r.tick);
    uv_timer_init(&r.loop, &r.mesh);
    r.tick.data = r.mesh.data = &r;
    uv_timer_start(&r.tick, on_tick, 1, 1);
    breed(&r); /* generation 1 */
    while (!r.done)
        uv_run(&r.loop, UV_RUN_ONCE);
    uv_close((uv_handle_t *)&r.tick, NULL);
    uv_close((uv_handle_t *)&r.mesh, NULL);
    uv_run(&r.loop, UV_RUN_DEFAULT);
    uv_loop_close(&r.loop);
    printf("%-22s %-8s seed %llu: %2u generations, breeding on the loop %8.3f ms a generation "
           "(worst %7.3f ms), timer at worst %6.2f ms late\n",
           label, off_loop ? "off loop" : "inline", (unsigned long long)seed, r.generations,
           (double)r.on_loop / 1e6 / (r.generations + 1), (double)r.worst_on_loop / 1e6,
           (double)r.worst_late / 1e6);
    snprintf(name, sizeof name, "%s %s, loop time per generation (seed %llu)", label,
             off_loop ? "off loop" : "inline", (unsigned long long)seed);
    bench_result(name, NULL, BENCH_INFO, "%.3f ms (worst %.3f ms)",
                 (double)r.on_loop / 1e6 / (r.generations + 1), (double)r.worst_on_loop / 1e6);
    ga_free(r.ga);
}

int main(void)
{
    /* The first breed on the pool also starts libuv's threads (once per process). */
    for (uint64_t seed = 1; seed <= 3; seed++) {
        run_one("guided (GP)", "guided", 0, 1, seed);
        run_one("guided (GP)", "guided", 0, 0, seed);
    }
    run_one("guided (Parzen)", "guided", 1, 1, 1);
    run_one("guided (Parzen)", "guided", 1, 0, 1);
    run_one("fast (paper)", "fast", 0, 1, 1);
    run_one("fast (paper)", "fast", 0, 0, 1);
    return 0;
}
