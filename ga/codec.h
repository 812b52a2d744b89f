/* ga/codec.h: binary chromosomes and the decoding of genes into design values.
 * A chromosome is one byte per bit (0 or 1), genes laid end to end, most significant bit
 * first. This module does no randomness and owns no memory. */
#ifndef GA_CODEC_H
#define GA_CODEC_H

#include <stddef.h>
#include <stdint.h>

#include "ga.h"

/* The gene width of var: its bits, or GA_BITS_DEFAULT when 0. */
unsigned ga_codec_bits(const struct ga_var *var);

/* Reads / writes the `width`-bit gene that starts at bit `offset`. */
uint32_t ga_codec_get(const uint8_t *chromosome, size_t offset, unsigned width);
void ga_codec_set(uint8_t *chromosome, size_t offset, unsigned width, uint32_t gene);

/* The decoded value of a gene: reals linear over [min, max] with both ends reachable,
 * ints the same rounded, categoricals and bools an index with an equal share of the genes
 * per value. */
double ga_codec_decode(const struct ga_var *var, uint32_t gene);

/* The gene whose decoding is nearest to value (the exact one for ints in reach, indices and
 * values on the grid). GA_EINVAL if value is outside the variable's domain, not an integer
 * where one is needed, or not finite. */
int ga_codec_encode(const struct ga_var *var, double value, uint32_t *gene);

/* Decodes a whole chromosome into values[space->nvars]. */
void ga_codec_decode_all(const struct ga_space *space, const uint8_t *chromosome,
                         double *values);

#endif
