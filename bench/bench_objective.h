/* bench_objective.h: the synthetic design space and objective the GA benchmarks run on (no
 * mesher): six variables of every type, and a bowl with its minimum inside the box and a
 * categorical penalty. */
#ifndef BENCH_BENCH_OBJECTIVE_H
#define BENCH_BENCH_OBJECTIVE_H

#include <math.h>

#include "../ga/ga.h"

static const struct ga_var bench_vars[] = {
    {"size", GA_REAL, 0.2, 2.0, 0, 0},     {"factor", GA_REAL, 0.5, 2.0, 0, 0},
    {"curvature", GA_REAL, 0, 12, 0, 0},   {"algorithm", GA_CATEGORICAL, 0, 0, 6, 0},
    {"recombine", GA_BOOL, 0, 0, 0, 0},    {"smoothing", GA_INT, 0, 10, 0, 0},
};
static const struct ga_space bench_space = {bench_vars, sizeof bench_vars / sizeof bench_vars[0]};

static inline double bench_objective(const double *v)
{
    double s = 0;
    for (int k = 0; k < 3; k++)
        s += (v[k] - 0.7 - 0.5 * k) * (v[k] - 0.7 - 0.5 * k);
    return 1 + s + (v[3] == 2 ? 0 : 0.3) + (v[4] ? 0 : 0.2) + 0.02 * fabs(v[5] - 4);
}

#endif
