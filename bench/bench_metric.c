/* bench_metric.c: scoring throughput of mesh/metric on a 1,000,000-element quad mesh.
 * Prints elements/s for metric_measure (target: >= 10 M elements/s on one core) and the ratio
 * to the target, measured in this run. The mesh is a 1000 x 1000 grid with jittered interior
 * nodes so that every shape test does real work. */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "../mesh/mesh.h"
#include "../mesh/metric.h"

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int main(void)
{
    const int n = 1000, reps = 5;
    struct mesh m;
    struct metric_stats st;
    struct metric_workspace ws = METRIC_WORKSPACE_INIT;
    unsigned seed = 12345;
    double best = 1e30, rate;
    int i, j, r;

    mesh_init(&m);
    for (j = 0; j <= n; j++)
        for (i = 0; i <= n; i++) {
            double dx = 0, dy = 0;
            if (i > 0 && i < n && j > 0 && j < n) {
                seed = seed * 1103515245u + 12345u;
                dx = 0.2 * ((seed >> 8) / 16777216.0 - 0.5);
                seed = seed * 1103515245u + 12345u;
                dy = 0.2 * ((seed >> 8) / 16777216.0 - 0.5);
            }
            if (mesh_add_node(&m, (uint64_t)(j * (n + 1) + i + 1), i + dx, j + dy, 0) < 0)
                return 1;
        }
    for (j = 0; j < n; j++)
        for (i = 0; i < n; i++) {
            uint32_t a = (uint32_t)(j * (n + 1) + i);
            uint32_t q[4] = {a, a + 1, a + 2 + (uint32_t)n, a + 1 + (uint32_t)n};
            if (mesh_add_elem(&m, MESH_GMSH_QUAD4, (uint64_t)(j * n + i + 1), 1, q) < 0)
                return 1;
        }
    /* The first call allocates; a worker keeps its workspace, so warm calls are what counts.
     * Both are printed. */
    {
        double t0 = now();
        if (metric_measure(&m, 1.2, &st) < 0)
            return 1;
        printf("metric_measure, cold (fresh buffers): %.2f M elements/s\n",
               (double)m.nelems / (now() - t0) / 1e6);
    }
    for (r = 0; r < reps; r++) {
        double t0 = now(), dt;
        if (metric_measure_ws(&m, 1.2, &ws, &st) < 0)
            return 1;
        dt = now() - t0;
        if (dt < best)
            best = dt;
    }
    rate = (double)m.nelems / best;
    printf("metric_measure_ws, warm: %zu elements in %.1f ms (best of %d): %.2f M elements/s\n",
           m.nelems, best * 1e3, reps, rate / 1e6);
    printf("ratio to target (10 M elements/s): %.2f  [%s]\n", rate / 10e6,
           rate >= 10e6 ? "meets target" : "BELOW TARGET");
    printf("check: inverted=%zu oversize=%zu aspect_ratio_mean=%.4f\n", st.inverted, st.oversize,
           st.aspect_ratio_mean);
    metric_workspace_free(&ws);
    mesh_free(&m);
    return 0;
}
