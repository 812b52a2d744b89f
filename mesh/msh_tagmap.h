/* msh_tagmap.h: maps the 64-bit tags of an MSH file (node tags, entity keys) to dense indices.
 *
 * Tags are usually 1..n in order, so the map starts as an identity "tag = base + index" with no
 * memory at all, and turns into an open-addressing hash table at the first tag that breaks the
 * run. Its size follows the number of tags inserted, never a count or a tag value read from a
 * file, so a hostile file cannot make it huge. Not for general use outside the MSH code.
 */
#ifndef MESH_MSH_TAGMAP_H
#define MESH_MSH_TAGMAP_H

#include <stddef.h>
#include <stdint.h>

struct msh_tagmap {
    size_t count;    /* tags inserted; they map to 0 .. count-1 in insertion order */
    uint64_t base;   /* identity mode: tag i is base + i */
    int hashed;      /* 0: identity mode, 1: keys/vals in use */
    uint64_t seed;   /* per-map hash seed, so colliding tag sets cannot be precomputed */
    size_t cap;      /* power of two */
    uint64_t *keys;  /* owned */
    uint32_t *vals;  /* owned; UINT32_MAX marks an empty slot */
};

void msh_tagmap_init(struct msh_tagmap *t);
void msh_tagmap_free(struct msh_tagmap *t);

/* Appends `tag` with index t->count. Returns 0, 1 if the tag is already present (nothing is
 * inserted), or MESH_ENOMEM. At most UINT32_MAX - 1 tags. */
int msh_tagmap_add(struct msh_tagmap *t, uint64_t tag);

static inline uint64_t msh_tagmap_mix(uint64_t x)
{
    /* splitmix64's finaliser: a bijection with good avalanche. */
    x ^= x >> 30;
    x *= UINT64_C(0xbf58476d1ce4e5b9);
    x ^= x >> 27;
    x *= UINT64_C(0x94d049bb133111eb);
    x ^= x >> 31;
    return x;
}

/* Index of `tag`, or -1 if absent. */
static inline int64_t msh_tagmap_find(const struct msh_tagmap *t, uint64_t tag)
{
    size_t i, mask;

    if (!t->hashed) {
        uint64_t off = tag - t->base; /* wraps for tag < base: then off >= count */
        return off < t->count ? (int64_t)off : -1;
    }
    mask = t->cap - 1;
    for (i = (size_t)msh_tagmap_mix(tag ^ t->seed) & mask;; i = (i + 1) & mask) {
        if (t->vals[i] == UINT32_MAX)
            return -1;
        if (t->keys[i] == tag)
            return t->vals[i];
    }
}

#endif
