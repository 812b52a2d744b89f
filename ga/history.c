/* ga/history.c: every distinct parameter set told to the GA, in order, with an open-
 * addressing hash index over the decoded values: the paper's "reverse lookup" that makes a
 * repeated parameter set a clone. The arrays live in struct ga (ga/ga_int.h). */
#include <stdlib.h>
#include <string.h>

#include "ga_int.h"

/* -0.0 and 0.0 are the same parameter; the hash must agree with ==. */
static uint64_t value_bits(double v)
{
    uint64_t bits;
    if (v == 0)
        v = 0;
    memcpy(&bits, &v, sizeof bits);
    return bits;
}

static uint64_t hash_values(const double *values, size_t n)
{
    uint64_t h = 0x243f6a8885a308d3u;
    for (size_t i = 0; i < n; i++) {
        h ^= value_bits(values[i]);
        h *= 0x9e3779b97f4a7c15u;
        h ^= h >> 29;
    }
    return h;
}

int ga_history_same(const double *a, const double *b, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (a[i] != b[i])
            return 0;
    return 1;
}

size_t ga_history_find(const struct ga *ga, const double *values)
{
    if (ga->tablecap == 0)
        return SIZE_MAX;
    size_t mask = ga->tablecap - 1;
    for (size_t slot = hash_values(values, ga->nvars) & mask;; slot = (slot + 1) & mask) {
        size_t h = ga->table[slot];
        if (h == SIZE_MAX)
            return SIZE_MAX;
        if (ga_history_same(&ga->hvalues[h * ga->nvars], values, ga->nvars))
            return h;
    }
}

static void table_put(struct ga *ga, size_t h)
{
    size_t mask = ga->tablecap - 1;
    size_t slot = hash_values(&ga->hvalues[h * ga->nvars], ga->nvars) & mask;
    while (ga->table[slot] != SIZE_MAX)
        slot = (slot + 1) & mask;
    ga->table[slot] = h;
}

static int history_reserve(struct ga *ga)
{
    if (ga->nhist == ga->histcap) {
        size_t cap = ga->histcap ? 2 * ga->histcap : 64;
        double *v = realloc(ga->hvalues, cap * ga->nvars * sizeof *v);
        if (!v)
            return GA_ENOMEM;
        ga->hvalues = v;
        double *s = realloc(ga->hscore, cap * sizeof *s);
        if (!s)
            return GA_ENOMEM;
        ga->hscore = s;
        uint8_t *f = realloc(ga->hfailed, cap);
        if (!f)
            return GA_ENOMEM;
        ga->hfailed = f;
        uint8_t *e = realloc(ga->hexternal, cap);
        if (!e)
            return GA_ENOMEM;
        ga->hexternal = e;
        uint8_t *p = realloc(ga->hprior, cap);
        if (!p)
            return GA_ENOMEM;
        ga->hprior = p;
        uint8_t *m = realloc(ga->hmesh, cap * 32);
        if (!m)
            return GA_ENOMEM;
        ga->hmesh = m;
        uint8_t *hm = realloc(ga->hhasmesh, cap);
        if (!hm)
            return GA_ENOMEM;
        ga->hhasmesh = hm;
        ga->histcap = cap;
    }
    /* Keep the table at most half full so probes stay short. */
    if (2 * (ga->nhist + 1) > ga->tablecap) {
        size_t cap = ga->tablecap ? 2 * ga->tablecap : 128;
        size_t *t = malloc(cap * sizeof *t);
        if (!t)
            return GA_ENOMEM;
        free(ga->table);
        ga->table = t;
        ga->tablecap = cap;
        for (size_t i = 0; i < cap; i++)
            t[i] = SIZE_MAX;
        for (size_t h = 0; h < ga->nhist; h++)
            table_put(ga, h);
    }
    return 0;
}

/* The best is the lowest successful score of this job's entries, the earliest on a tie. */
static void consider_best(struct ga *ga, size_t h)
{
    size_t b = ga->best;
    if (b == SIZE_MAX || ga->hscore[h] < ga->hscore[b] ||
        (ga->hscore[h] == ga->hscore[b] && h < b))
        ga->best = h;
}

void ga_history_adopt(struct ga *ga, size_t h)
{
    if (!ga->hprior[h])
        return;
    ga->hprior[h] = 0;
    ga->priors--;
    ga->changed[ga->nchanged++] = h; /* room reserved when it was added */
    if (ga->hfailed[h])
        ga->failures++;
    else
        consider_best(ga, h);
}

int ga_history_add(struct ga *ga, const double *values, double score, int failed,
                   int external, int prior, const uint8_t *mesh)
{
    int rc = history_reserve(ga);
    if (rc < 0)
        return rc;
    /* Every prior entry may be adopted once: the change log has room for all of them. */
    if (prior && ga->nchanged + ga->priors + 1 > ga->changedcap) {
        size_t cap = ga->changedcap ? 2 * ga->changedcap : 64;
        size_t *c = realloc(ga->changed, cap * sizeof *c);
        if (!c)
            return GA_ENOMEM;
        ga->changed = c;
        ga->changedcap = cap;
    }
    size_t h = ga->nhist++;
    memcpy(&ga->hvalues[h * ga->nvars], values, ga->nvars * sizeof *values);
    ga->hscore[h] = failed ? 0 : score;
    ga->hfailed[h] = failed != 0;
    ga->hexternal[h] = external != 0;
    ga->hprior[h] = prior != 0;
    ga->hhasmesh[h] = mesh != NULL;
    if (mesh)
        memcpy(&ga->hmesh[h * 32], mesh, 32);
    else
        memset(&ga->hmesh[h * 32], 0, 32);
    table_put(ga, h);
    if (prior)
        ga->priors++;
    else if (failed)
        ga->failures++;
    else
        consider_best(ga, h);
    return 0;
}
