/* msh_tagmap.c: identity-or-hash tag map (msh_tagmap.h). */
#include "msh_tagmap.h"

#include <stdlib.h>
#include <string.h>

#include "mesh.h"

void msh_tagmap_init(struct msh_tagmap *t)
{
    static uint64_t counter;

    memset(t, 0, sizeof(*t));
    /* Not cryptographic: enough that a file cannot be prepared against a fixed hash. */
    t->seed = msh_tagmap_mix((uint64_t)(uintptr_t)t ^ (++counter * UINT64_C(0x9e3779b97f4a7c15)) ^
                             (uint64_t)(uintptr_t)&counter);
}

void msh_tagmap_free(struct msh_tagmap *t)
{
    free(t->keys);
    free(t->vals);
    t->keys = NULL;
    t->vals = NULL;
    t->cap = 0;
    t->hashed = 0;
    t->count = 0;
}

/* Inserts without growing; the caller keeps the load at most one half. */
static int put(struct msh_tagmap *t, uint64_t tag, uint32_t val)
{
    size_t mask = t->cap - 1, i;

    for (i = (size_t)msh_tagmap_mix(tag ^ t->seed) & mask;; i = (i + 1) & mask) {
        if (t->vals[i] == UINT32_MAX) {
            t->keys[i] = tag;
            t->vals[i] = val;
            return 0;
        }
        if (t->keys[i] == tag)
            return 1;
    }
}

static int rehash(struct msh_tagmap *t, size_t ncap)
{
    uint64_t *keys = malloc(ncap * sizeof(*keys));
    uint32_t *vals = malloc(ncap * sizeof(*vals));
    uint64_t *okeys = t->keys;
    uint32_t *ovals = t->vals;
    size_t ocap = t->cap, i;

    if (!keys || !vals || ncap > SIZE_MAX / sizeof(*keys)) {
        free(keys);
        free(vals);
        return MESH_ENOMEM;
    }
    memset(vals, 0xff, ncap * sizeof(*vals));
    t->keys = keys;
    t->vals = vals;
    t->cap = ncap;
    if (!t->hashed) {
        /* Leaving identity mode: materialise base .. base+count-1. */
        for (i = 0; i < t->count; i++)
            put(t, t->base + i, (uint32_t)i);
        t->hashed = 1;
    } else {
        for (i = 0; i < ocap; i++)
            if (ovals[i] != UINT32_MAX)
                put(t, okeys[i], ovals[i]);
    }
    free(okeys);
    free(ovals);
    return 0;
}

int msh_tagmap_add(struct msh_tagmap *t, uint64_t tag)
{
    int rc;

    if (t->count >= UINT32_MAX - 1)
        return MESH_ENOMEM;
    if (!t->hashed) {
        if (t->count == 0)
            t->base = tag;
        if (tag == t->base + t->count) {
            t->count++;
            return 0;
        }
        if (tag - t->base < t->count)
            return 1; /* a repeat inside the run */
    }
    if (!t->hashed || 2 * (t->count + 1) > t->cap) {
        size_t ncap = t->cap ? t->cap : 64;
        while (2 * (t->count + 1) > ncap)
            ncap *= 2;
        if ((rc = rehash(t, ncap)) < 0)
            return rc;
    }
    if (put(t, tag, (uint32_t)t->count))
        return 1;
    t->count++;
    return 0;
}
