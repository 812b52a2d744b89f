/* ga/codec.c: gene <-> value mapping. Every branch is exact integer arithmetic or a single
 * IEEE operation, so decoding is identical on every machine. */
#include <math.h>

#include "codec.h"

unsigned ga_codec_bits(const struct ga_var *var)
{
    return var->bits ? var->bits : GA_BITS_DEFAULT;
}

uint32_t ga_codec_get(const uint8_t *chromosome, size_t offset, unsigned width)
{
    uint32_t gene = 0;
    for (unsigned i = 0; i < width; i++)
        gene = (gene << 1) | (chromosome[offset + i] & 1u);
    return gene;
}

void ga_codec_set(uint8_t *chromosome, size_t offset, unsigned width, uint32_t gene)
{
    for (unsigned i = 0; i < width; i++)
        chromosome[offset + i] = (gene >> (width - 1 - i)) & 1u;
}

static unsigned nlevels(const struct ga_var *var)
{
    return var->type == GA_BOOL ? 2 : var->nvalues;
}

double ga_codec_decode(const struct ga_var *var, uint32_t gene)
{
    unsigned bits = ga_codec_bits(var);
    uint64_t top = ((uint64_t)1 << bits) - 1;
    double t, v;

    switch (var->type) {
    case GA_REAL:
    case GA_INT:
        /* The top gene is pinned to max: min + (max - min) * 1 can round one ulp short. */
        t = (double)gene / (double)top;
        v = gene == top ? var->max : var->min + (var->max - var->min) * t;
        return var->type == GA_INT ? round(v) : v;
    case GA_CATEGORICAL:
    case GA_BOOL:
        /* floor(gene * n / 2^bits): each value owns a band of equal width. bits <= 30 and
         * n <= 2^bits keep the product below 2^60. */
        return (double)(((uint64_t)gene * nlevels(var)) >> bits);
    }
    return 0;
}

int ga_codec_encode(const struct ga_var *var, double value, uint32_t *gene)
{
    unsigned bits = ga_codec_bits(var);
    uint64_t top = ((uint64_t)1 << bits) - 1;
    uint64_t n, idx;
    double t;

    if (!isfinite(value))
        return GA_EINVAL;
    switch (var->type) {
    case GA_INT:
        if (value != round(value))
            return GA_EINVAL;
        /* fall through */
    case GA_REAL:
        if (value < var->min || value > var->max)
            return GA_EINVAL;
        if (var->max == var->min) {
            *gene = 0;
            return 0;
        }
        t = round((value - var->min) / (var->max - var->min) * (double)top);
        *gene = t < 0 ? 0 : t > (double)top ? (uint32_t)top : (uint32_t)t;
        return 0;
    case GA_CATEGORICAL:
    case GA_BOOL:
        n = nlevels(var);
        if (value != round(value) || value < 0 || value >= (double)n)
            return GA_EINVAL;
        /* The first gene of the value's band: ceil(idx * 2^bits / n). */
        idx = (uint64_t)value;
        *gene = (uint32_t)(((idx << bits) + n - 1) / n);
        return 0;
    }
    return GA_EINVAL;
}

void ga_codec_decode_all(const struct ga_space *space, const uint8_t *chromosome,
                         double *values)
{
    size_t offset = 0;
    for (size_t i = 0; i < space->nvars; i++) {
        const struct ga_var *var = &space->vars[i];
        unsigned bits = ga_codec_bits(var);
        values[i] = ga_codec_decode(var, ga_codec_get(chromosome, offset, bits));
        offset += bits;
    }
}
