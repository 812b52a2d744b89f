/* ga/ops.c: selection, crossover and mutation (paper section 4). */
#include "ops.h"

#include <string.h>

void ga_ops_fitness(const double *score, const int *failed, size_t n, double *fitness)
{
    double best = 0, worst = 0;
    size_t ok = 0;

    for (size_t i = 0; i < n; i++) {
        if (failed[i])
            continue;
        if (ok == 0 || score[i] < best)
            best = score[i];
        if (ok == 0 || score[i] > worst)
            worst = score[i];
        ok++;
    }
    if (ok == 0 || worst == best) {
        /* Nothing tells the parents apart; failures still never breed while any success
         * exists. */
        for (size_t i = 0; i < n; i++)
            fitness[i] = ok == 0 || !failed[i] ? 1.0 : 0.0;
        return;
    }
    /* Windowing (Goldberg 1989): subtract from the worst so the scale of the scores does
     * not matter, plus a floor of (worst - best) / n so the worst parent keeps a chance. */
    double slice = (worst - best) / (double)n;
    for (size_t i = 0; i < n; i++)
        fitness[i] = failed[i] ? 0.0 : (worst - score[i]) + slice;
}

size_t ga_ops_roulette(const double *fitness, size_t n, struct ga_rng *rng)
{
    double sum = 0;
    for (size_t i = 0; i < n; i++)
        sum += fitness[i];
    if (!(sum > 0))
        return (size_t)ga_rng_below(rng, n);
    double spin = ga_rng_uniform(rng) * sum, acc = 0;
    size_t last = 0;
    for (size_t i = 0; i < n; i++) {
        if (fitness[i] <= 0)
            continue;
        acc += fitness[i];
        last = i;
        if (spin < acc)
            return i;
    }
    /* Rounding in the running sum can leave spin just above acc: the last slice owns it. */
    return last;
}

static int better(const double *score, const int *failed, size_t i, size_t j)
{
    if (failed[i] != failed[j])
        return !failed[i];
    return !failed[i] && score[i] < score[j];
}

size_t ga_ops_tournament(const double *score, const int *failed, size_t n, unsigned k,
                         struct ga_rng *rng)
{
    size_t winner = (size_t)ga_rng_below(rng, n);
    for (unsigned round = 1; round < k; round++) {
        size_t other = (size_t)ga_rng_below(rng, n);
        if (better(score, failed, other, winner))
            winner = other;
    }
    return winner;
}

void ga_ops_crossover(const uint8_t *a, const uint8_t *b, size_t nbits, size_t point,
                      uint8_t *c1, uint8_t *c2)
{
    for (size_t i = 0; i < nbits; i++) {
        c1[i] = i < point ? a[i] : b[i];
        c2[i] = i < point ? b[i] : a[i];
    }
}

size_t ga_ops_mutate(uint8_t *chromosome, size_t nbits, double pm, struct ga_rng *rng)
{
    size_t flips = 0;
    if (pm <= 0)
        return 0;
    for (size_t i = 0; i < nbits; i++) {
        if (ga_rng_uniform(rng) < pm) {
            chromosome[i] ^= 1;
            flips++;
        }
    }
    return flips;
}

void ga_ops_sort(size_t *idx, size_t *buf, size_t n,
                 int (*before)(const void *ctx, size_t a, size_t b), const void *ctx)
{
    for (size_t width = 1; width < n; width *= 2) {
        for (size_t lo = 0; lo < n; lo += 2 * width) {
            size_t mid = lo + width < n ? lo + width : n;
            size_t hi = lo + 2 * width < n ? lo + 2 * width : n;
            size_t i = lo, j = mid, k = lo;
            while (i < mid && j < hi)
                buf[k++] = before(ctx, idx[j], idx[i]) ? idx[j++] : idx[i++];
            while (i < mid)
                buf[k++] = idx[i++];
            while (j < hi)
                buf[k++] = idx[j++];
        }
        memcpy(idx, buf, n * sizeof *idx);
    }
}
