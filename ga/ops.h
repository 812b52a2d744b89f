/* ga/ops.h: the genetic operators on fixed inputs: fitness for the roulette wheel,
 * roulette and tournament selection, one-point crossover and bit-flip mutation.
 * Randomness comes only from the ga_rng passed in; nothing here allocates. */
#ifndef GA_OPS_H
#define GA_OPS_H

#include <stddef.h>
#include <stdint.h>

#include "rng.h"

/* Turns scores (lower is better) into roulette fitness (higher is better, >= 0):
 *   f = (worst - score) + (worst - best) / n      over the successful scores,
 * so the best gets the biggest slice, the worst successful one still a small one, and a
 * failure 0. When every score is equal, or every one failed, all get 1 (a uniform draw). */
void ga_ops_fitness(const double *score, const int *failed, size_t n, double *fitness);

/* Spins the wheel: index i with probability fitness[i] / sum. If the sum is 0, uniform. */
size_t ga_ops_roulette(const double *fitness, size_t n, struct ga_rng *rng);

/* Draws k indices with replacement and returns the one with the lowest score, failures
 * losing to any success and ties going to the first drawn. */
size_t ga_ops_tournament(const double *score, const int *failed, size_t n, unsigned k,
                         struct ga_rng *rng);

/* One-point crossover at `point` (1 .. nbits-1): c1 = a[0..point) b[point..),
 * c2 = b[0..point) a[point..). */
void ga_ops_crossover(const uint8_t *a, const uint8_t *b, size_t nbits, size_t point,
                      uint8_t *c1, uint8_t *c2);

/* Flips each bit with probability pm; returns how many flipped. */
size_t ga_ops_mutate(uint8_t *chromosome, size_t nbits, double pm, struct ga_rng *rng);

/* Sorts the indices idx[0..n) so that before(ctx, a, b) holds for every a placed ahead of b
 * that it can tell apart: a bottom-up merge sort with buf[0..n) as room. Stable and
 * independent of the C library's qsort, so a run orders the same on every machine. */
void ga_ops_sort(size_t *idx, size_t *buf, size_t n,
                 int (*before)(const void *ctx, size_t a, size_t b), const void *ctx);

#endif
