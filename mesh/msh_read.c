/* msh_read.c: the MSH 2.2 / 4.1 reader (msh.h), ASCII and binary.
 *
 * The whole file is in memory; msh_scan does the bounds-checked tokenising and error positions,
 * this file knows the sections. Counts read from the file are never trusted for allocation: a
 * binary block is first checked against the bytes that remain, and ASCII records grow the mesh
 * one by one, so memory follows what the file actually holds.
 */
#include "msh.h"

#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include "msh_scan.h"
#include "msh_tagmap.h"

/* An entity of a 2.2 file, gathered from its elements' tags. */
struct ent22 {
    int dim;
    int32_t tag;
    int *phys; /* owned */
    size_t nphys, cap;
};

struct reader {
    struct msh_scan s;
    struct mesh *m;
    int version;   /* 2 or 4; 0 before $MeshFormat */
    int szt;       /* width of size_t in a 4.1 binary file */
    struct msh_tagmap nodes; /* node tag -> index into m->xyz */
    struct msh_tagmap entkeys; /* (dim, tag) -> index into ents (2.2) or seen (4.1) */
    struct ent22 *ents;
    size_t nents, cap_ents;
    size_t *dedupe; /* 2.2 copies of an element per physical group: open-addressing table */
    size_t cap_dedupe, ndedupe;
    int *ibuf;      /* scratch for physical tags */
    size_t cap_ibuf;
};

static uint64_t entity_key(int dim, int32_t tag)
{
    return ((uint64_t)(uint32_t)dim << 32) | (uint32_t)tag;
}

static int grow_ibuf(struct reader *r, size_t need)
{
    size_t ncap = r->cap_ibuf ? r->cap_ibuf : 16;
    int *p;

    if (need <= r->cap_ibuf)
        return 0;
    while (ncap < need) {
        if (ncap > SIZE_MAX / 2 / sizeof(int))
            return MESH_ENOMEM;
        ncap *= 2;
    }
    p = realloc(r->ibuf, ncap * sizeof(int));
    if (!p)
        return MESH_ENOMEM;
    r->ibuf = p;
    r->cap_ibuf = ncap;
    return 0;
}

static int nomem(struct reader *r)
{
    msh_scan_error(&r->s, r->s.tok, "out of memory");
    return MESH_ENOMEM;
}

/* ---- values that are text in ASCII files and fixed-width binary in binary ones ---- */

static int rd_size(struct reader *r, uint64_t *v, const char *what)
{
    int rc;

    if (!r->s.binary)
        return msh_scan_u64(&r->s, v, what);
    if ((rc = msh_scan_need(&r->s, (size_t)r->szt, what)) < 0)
        return rc;
    *v = msh_load_szt(r->s.buf + r->s.pos, r->szt);
    r->s.pos += (size_t)r->szt;
    return 0;
}

static int rd_int(struct reader *r, int *v, const char *what)
{
    int rc;

    if (!r->s.binary)
        return msh_scan_int(&r->s, v, what);
    if ((rc = msh_scan_need(&r->s, 4, what)) < 0)
        return rc;
    *v = msh_load_i32(r->s.buf + r->s.pos);
    r->s.pos += 4;
    return 0;
}

static int rd_f64(struct reader *r, double *v, const char *what)
{
    int rc;

    if (!r->s.binary)
        return msh_scan_double(&r->s, v, what);
    if ((rc = msh_scan_need(&r->s, 8, what)) < 0)
        return rc;
    *v = msh_load_f64(r->s.buf + r->s.pos);
    if (!isfinite(*v))
        return msh_scan_error(&r->s, r->s.pos, "%s is not a finite number", what);
    r->s.pos += 8;
    return 0;
}

/* After binary data the section ends with "\n$EndX"; in ASCII the same call checks that no
 * records are left over. */
static int end_section(struct reader *r, const char *end)
{
    return msh_scan_expect(&r->s, end);
}

/* ---- nodes and elements, shared by both versions ---- */

/* Page faults dominate reading a large mesh: on Linux, faulting 4 KiB pages costs more than the
 * parse itself. Arrays of several MiB are therefore asked to use transparent huge pages, which
 * Linux grants in its default "madvise" mode. Only a hint: without it, nothing changes. */
#define HUGE_MIN ((size_t)4 << 20)

static void advise_huge(void *p, size_t bytes)
{
#ifdef MADV_HUGEPAGE
    uintptr_t lo = ((uintptr_t)p + 4095) & ~(uintptr_t)4095;
    uintptr_t hi = ((uintptr_t)p + bytes) & ~(uintptr_t)4095;
    if (bytes >= HUGE_MIN && hi > lo)
        madvise((void *)lo, hi - lo, MADV_HUGEPAGE);
#else
    (void)p;
    (void)bytes;
#endif
}

/* Room for `nodes` nodes and `elems` surface elements, but never more than the rest of the file
 * could hold at `node_bytes` / `elem_bytes` bytes each (0: none of that kind): the counts are
 * the file's word. A hint: failure is ignored and appends grow as needed. */
static void reserve(struct reader *r, uint64_t nodes, size_t node_bytes, uint64_t elems,
                    size_t elem_bytes)
{
    size_t rem = r->s.len - r->s.pos;
    uint64_t n = node_bytes ? rem / node_bytes : 0, e = elem_bytes ? rem / elem_bytes : 0;

    if (mesh_reserve(r->m, (size_t)(nodes < n ? nodes : n), (size_t)(elems < e ? elems : e)))
        return;
    advise_huge(r->m->xyz, r->m->cap_nodes * 3 * sizeof(double));
    advise_huge(r->m->node_tags, r->m->cap_nodes * sizeof(uint64_t));
    advise_huge(r->m->elems, r->m->cap_elems * sizeof(*r->m->elems));
}

static int add_node(struct reader *r, uint64_t tag, size_t at)
{
    int rc = msh_tagmap_add(&r->nodes, tag);

    if (rc == 1)
        return msh_scan_error(&r->s, at, "node %llu is defined twice", (unsigned long long)tag);
    if (rc < 0 || mesh_add_node(r->m, tag, 0, 0, 0) < 0)
        return nomem(r);
    return 0;
}

static int set_xyz(struct reader *r, size_t index, const double *xyz, size_t at)
{
    if (!isfinite(xyz[0]) || !isfinite(xyz[1]) || !isfinite(xyz[2]))
        return msh_scan_error(&r->s, at, "node %llu has a coordinate that is not finite",
                              (unsigned long long)r->m->node_tags[index]);
    memcpy(r->m->xyz + 3 * index, xyz, 3 * sizeof(double));
    return 0;
}

static int node_index(struct reader *r, uint64_t elem, uint64_t node, size_t at, uint32_t *idx)
{
    int64_t i = msh_tagmap_find(&r->nodes, node);

    if (i < 0)
        return msh_scan_error(&r->s, at, "element %llu references node %llu, which is not defined",
                              (unsigned long long)elem, (unsigned long long)node);
    *idx = (uint32_t)i;
    return 0;
}

static int is_surface_type(int type)
{
    return type == MESH_GMSH_TRI3 || type == MESH_GMSH_QUAD4 || type == MESH_GMSH_TRI6 ||
           type == MESH_GMSH_QUAD9 || type == MESH_GMSH_QUAD8;
}

static int add_element(struct reader *r, int type, uint64_t tag, int32_t entity,
                       const uint32_t *nodes, int nn)
{
    int rc;

    if (is_surface_type(type))
        rc = mesh_add_elem(r->m, type, tag, entity, nodes);
    else
        rc = mesh_add_other(r->m, type, mesh_gmsh_type_dim(type), tag, entity, nodes,
                            (size_t)nn);
    return rc < 0 ? nomem(r) : 0;
}

/* Number of nodes of `type`, or an error naming the element. */
static int element_nodes(struct reader *r, int type, uint64_t tag, size_t at)
{
    int nn = mesh_gmsh_type_nodes(type);

    if (nn <= 0)
        return msh_scan_error(&r->s, at, "element %llu has unknown element type %d",
                              (unsigned long long)tag, type);
    return nn;
}

/* ---- $MeshFormat, $PhysicalNames, unknown sections ---- */

static int read_format(struct reader *r)
{
    const char *w;
    size_t n, at;
    int rc, type, size;

    if ((rc = msh_scan_eol(&r->s)) < 0 || (rc = msh_scan_word(&r->s, &w, &n, "a version")) < 0)
        return rc;
    at = r->s.tok;
    if (n == 3 && !memcmp(w, "4.1", 3))
        r->version = 4;
    else if ((n == 1 && w[0] == '2') || (n == 3 && w[0] == '2' && w[1] == '.' &&
                                         w[2] >= '0' && w[2] <= '2'))
        r->version = 2;
    else
        return msh_scan_error(&r->s, at, "MSH version '%.*s' is not supported (2.2 and 4.1 are)",
                              (int)(n < 16 ? n : 16), w);
    if ((rc = msh_scan_int(&r->s, &type, "the file type (0 ASCII, 1 binary)")) < 0)
        return rc;
    if (type != 0 && type != 1)
        return msh_scan_error(&r->s, r->s.tok, "file type %d is neither 0 (ASCII) nor 1 (binary)",
                              type);
    if ((rc = msh_scan_int(&r->s, &size, "the data size")) < 0)
        return rc;
    if (r->version == 4 && (size == 4 || size == 8))
        r->szt = size;
    else if (size != 8)
        return msh_scan_error(&r->s, r->s.tok, "data size %d is not supported (%s)", size,
                              r->version == 4 ? "4 or 8" : "8");
    if ((rc = msh_scan_eol(&r->s)) < 0)
        return rc;
    if (type == 1) {
        int one;
        r->s.binary = 1;
        if ((rc = msh_scan_need(&r->s, 4, "the endianness marker")) < 0)
            return rc;
        one = msh_load_i32(r->s.buf + r->s.pos);
        if (one == 0x01000000)
            return msh_scan_error(&r->s, r->s.pos, "big-endian binary files are not supported");
        if (one != 1)
            return msh_scan_error(&r->s, r->s.pos, "endianness marker is %d, expected 1", one);
        r->s.pos += 4;
    }
    return end_section(r, "$EndMeshFormat");
}

static int read_physical_names(struct reader *r)
{
    char name[1024];
    uint64_t count, i;
    int rc, dim, tag;

    if ((rc = msh_scan_u64(&r->s, &count, "the number of physical names")) < 0)
        return rc;
    for (i = 0; i < count; i++) {
        if ((rc = msh_scan_int(&r->s, &dim, "a physical group dimension")) < 0)
            return rc;
        if (dim < 0 || dim > 3)
            return msh_scan_error(&r->s, r->s.tok, "physical group dimension %d is not 0..3", dim);
        if ((rc = msh_scan_int(&r->s, &tag, "a physical group tag")) < 0 ||
            (rc = msh_scan_quoted(&r->s, name, sizeof(name), "a quoted physical name")) < 0)
            return rc;
        if (mesh_add_physical(r->m, dim, tag, name) < 0)
            return nomem(r);
    }
    return end_section(r, "$EndPhysicalNames");
}

/* Skips to the line "$End<name>" after the header of section `name` (e.g. "$Comments"). The data
 * may be binary, so the search is for the end marker at a line start, not a parse. */
static int skip_section(struct reader *r, const char *name, size_t nlen, size_t at)
{
    const char *b = r->s.buf;
    size_t pos = r->s.pos, len = r->s.len, need = nlen + 3; /* "$End" + name without '$' */

    while (pos < len) {
        const char *d = memchr(b + pos, '$', len - pos);
        size_t i;
        if (!d)
            break;
        i = (size_t)(d - b);
        if (i > 0 && (b[i - 1] == '\n' || b[i - 1] == '\r') && len - i >= need &&
            !memcmp(b + i, "$End", 4) && !memcmp(b + i + 4, name + 1, nlen - 1) &&
            (i + need == len || b[i + need] == '\n' || b[i + need] == '\r' ||
             b[i + need] == ' ' || b[i + need] == '\t')) {
            r->s.pos = i + need;
            return 0;
        }
        pos = i + 1;
    }
    return msh_scan_error(&r->s, at, "section %.*s has no $End%.*s", (int)(nlen < 40 ? nlen : 40),
                          name, (int)(nlen - 1 < 40 ? nlen - 1 : 40), name + 1);
}

/* ---- MSH 2.2 ---- */

static int read_nodes22(struct reader *r)
{
    uint64_t count, i, tag;
    double xyz[3];
    int rc;

    if ((rc = msh_scan_u64(&r->s, &count, "the number of nodes")) < 0)
        return rc;
    if (r->s.binary) {
        const char *p;
        if ((rc = msh_scan_eol(&r->s)) < 0)
            return rc;
        if (count > (r->s.len - r->s.pos) / 28)
            return msh_scan_error(&r->s, r->s.pos, "%llu nodes need %llu bytes but only %zu remain",
                                  (unsigned long long)count, (unsigned long long)count * 28,
                                  r->s.len - r->s.pos);
        reserve(r, count, 28, 0, 0);
        for (i = 0; i < count; i++) {
            size_t at = r->s.pos;
            int32_t t;
            p = r->s.buf + at;
            t = msh_load_i32(p);
            if (t < 0)
                return msh_scan_error(&r->s, at, "node tag %d is negative", t);
            if ((rc = add_node(r, (uint64_t)t, at)) < 0)
                return rc;
            memcpy(xyz, p + 4, sizeof(xyz));
            if ((rc = set_xyz(r, r->m->nnodes - 1, xyz, at)) < 0)
                return rc;
            r->s.pos += 28;
        }
        return end_section(r, "$EndNodes");
    }
    /* A node line is at least "1 0 0 0\n": reserve no more than the bytes left could hold. */
    reserve(r, count, 8, 0, 0);
    for (i = 0; i < count; i++) {
        if ((rc = msh_scan_u64(&r->s, &tag, "a node tag")) < 0)
            return rc;
        size_t at = r->s.tok;
        if ((rc = add_node(r, tag, at)) < 0 ||
            (rc = msh_scan_double(&r->s, &xyz[0], "an x coordinate")) < 0 ||
            (rc = msh_scan_double(&r->s, &xyz[1], "a y coordinate")) < 0 ||
            (rc = msh_scan_double(&r->s, &xyz[2], "a z coordinate")) < 0 ||
            (rc = set_xyz(r, r->m->nnodes - 1, xyz, at)) < 0)
            return rc;
    }
    return end_section(r, "$EndNodes");
}

/* Records physical group `phys` for the 2.2 entity (dim, tag). */
static int note_entity22(struct reader *r, int dim, int32_t tag, int phys)
{
    int64_t i = msh_tagmap_find(&r->entkeys, entity_key(dim, tag));
    struct ent22 *e;
    size_t k;

    if (i < 0) {
        if (r->nents == r->cap_ents) {
            size_t ncap = r->cap_ents ? 2 * r->cap_ents : 16;
            struct ent22 *p = realloc(r->ents, ncap * sizeof(*p));
            if (!p)
                return nomem(r);
            r->ents = p;
            r->cap_ents = ncap;
        }
        if (msh_tagmap_add(&r->entkeys, entity_key(dim, tag)) < 0)
            return nomem(r);
        i = (int64_t)r->nents++;
        memset(&r->ents[i], 0, sizeof(r->ents[i]));
        r->ents[i].dim = dim;
        r->ents[i].tag = tag;
    }
    e = &r->ents[i];
    if (phys == 0)
        return 0;
    for (k = 0; k < e->nphys; k++)
        if (e->phys[k] == phys)
            return 0;
    if (e->nphys == e->cap) {
        size_t ncap = e->cap ? 2 * e->cap : 4;
        int *p = realloc(e->phys, ncap * sizeof(int));
        if (!p)
            return nomem(r);
        e->phys = p;
        e->cap = ncap;
    }
    e->phys[e->nphys++] = phys;
    return 0;
}

/* Seeded like the tag maps, so a file cannot be built to collide. */
static uint64_t element_hash(uint64_t seed, int type, int32_t entity, const uint32_t *nodes,
                             int nn)
{
    uint64_t h = msh_tagmap_mix(seed ^ (((uint64_t)(uint32_t)type << 32) | (uint32_t)entity));
    int i;

    for (i = 0; i < nn; i++)
        h = msh_tagmap_mix(h ^ nodes[i]);
    return h;
}

/* The element a dedupe slot refers to: (ref >> 1) indexes elems (ref & 1 == 0) or others. */
static int same_element(const struct mesh *m, size_t ref, int type, int32_t entity,
                        const uint32_t *nodes, int nn)
{
    if (!(ref & 1)) {
        const struct mesh_elem *e = &m->elems[ref >> 1];
        return e->gmsh_type == type && e->entity == entity &&
               !memcmp(e->node, nodes, (size_t)nn * sizeof(uint32_t));
    } else {
        const struct mesh_other *o = &m->others[ref >> 1];
        return o->gmsh_type == type && o->entity == entity && o->nnodes == (size_t)nn &&
               !memcmp(m->other_nodes + o->first, nodes, (size_t)nn * sizeof(uint32_t));
    }
}

/* Gmsh writes a 2.2 element once per physical group of its entity, under new element tags.
 * Returns 1 if this element is such a copy of one already read, else records it and returns 0.
 * Only elements with a physical tag can be copies, so only they are hashed. */
static int dedupe22(struct reader *r, int type, int32_t entity, const uint32_t *nodes, int nn)
{
    uint64_t h = element_hash(r->nodes.seed, type, entity, nodes, nn);
    size_t mask, i, ref;

    if (2 * (r->ndedupe + 1) > r->cap_dedupe) {
        size_t ncap = r->cap_dedupe ? 2 * r->cap_dedupe : 1024, j;
        size_t *t = calloc(ncap, sizeof(*t));
        if (!t)
            return nomem(r);
        for (j = 0; j < r->cap_dedupe; j++) {
            size_t v = r->dedupe[j], k;
            const uint32_t *nd;
            int tp, cnt;
            int32_t en;
            if (!v)
                continue;
            if (!((v - 1) & 1)) {
                const struct mesh_elem *e = &r->m->elems[(v - 1) >> 1];
                tp = e->gmsh_type, en = e->entity, nd = e->node, cnt = e->nnodes;
            } else {
                const struct mesh_other *o = &r->m->others[(v - 1) >> 1];
                tp = o->gmsh_type, en = o->entity, nd = r->m->other_nodes + o->first;
                cnt = (int)o->nnodes;
            }
            for (k = element_hash(r->nodes.seed, tp, en, nd, cnt) & (ncap - 1); t[k]; k = (k + 1) & (ncap - 1))
                ;
            t[k] = v;
        }
        free(r->dedupe);
        r->dedupe = t;
        r->cap_dedupe = ncap;
    }
    mask = r->cap_dedupe - 1;
    for (i = h & mask; r->dedupe[i]; i = (i + 1) & mask)
        if (same_element(r->m, r->dedupe[i] - 1, type, entity, nodes, nn))
            return 1;
    ref = is_surface_type(type) ? r->m->nelems << 1 : (r->m->nothers << 1) | 1;
    r->dedupe[i] = ref + 1;
    r->ndedupe++;
    return 0;
}

/* One 2.2 element whose nodes are resolved: entity bookkeeping, copy merging, then the mesh. */
static int add_element22(struct reader *r, int type, uint64_t tag, int phys, int32_t elementary,
                         const uint32_t *nodes, int nn)
{
    int rc, dim = mesh_gmsh_type_dim(type);

    if (elementary != 0 && (rc = note_entity22(r, dim, elementary, phys)) < 0)
        return rc;
    if (phys != 0) {
        if ((rc = dedupe22(r, type, elementary, nodes, nn)) < 0)
            return rc;
        if (rc == 1)
            return 0;
    }
    return add_element(r, type, tag, elementary, nodes, nn);
}

static int read_elements22_binary(struct reader *r, uint64_t count)
{
    uint32_t nodes[1000];
    uint64_t done = 0;
    int rc;

    if ((rc = msh_scan_eol(&r->s)) < 0)
        return rc;
    while (done < count) {
        int32_t type, n, ntags;
        int nn;
        size_t per, k;
        uint64_t j;
        if ((rc = msh_scan_need(&r->s, 12, "an element header (type, count, tags)")) < 0)
            return rc;
        type = msh_load_i32(r->s.buf + r->s.pos);
        n = msh_load_i32(r->s.buf + r->s.pos + 4);
        ntags = msh_load_i32(r->s.buf + r->s.pos + 8);
        nn = mesh_gmsh_type_nodes(type);
        if (nn <= 0)
            return msh_scan_error(&r->s, r->s.pos, "unknown element type %d", type);
        if (n <= 0 || (uint64_t)n > count - done)
            return msh_scan_error(&r->s, r->s.pos + 4,
                                  "element header gives %d elements, but %llu remain of %llu", n,
                                  (unsigned long long)(count - done),
                                  (unsigned long long)count);
        if (ntags < 0 || ntags > 1000)
            return msh_scan_error(&r->s, r->s.pos + 8, "element header gives %d tags", ntags);
        r->s.pos += 12;
        per = 4 * (1 + (size_t)ntags + (size_t)nn);
        if ((size_t)n > (r->s.len - r->s.pos) / per)
            return msh_scan_error(&r->s, r->s.pos,
                                  "%d elements of type %d need %zu bytes but only %zu remain", n,
                                  type, (size_t)n * per, r->s.len - r->s.pos);
        if (is_surface_type(type))
            reserve(r, 0, 0, (uint64_t)n, per);
        for (j = 0; j < (uint64_t)n; j++) {
            const char *p = r->s.buf + r->s.pos;
            int32_t tag = msh_load_i32(p), phys = 0, elementary = 0;
            if (ntags > 0)
                phys = msh_load_i32(p + 4);
            if (ntags > 1)
                elementary = msh_load_i32(p + 8);
            p += 4 * (1 + (size_t)ntags);
            for (k = 0; k < (size_t)nn; k++) {
                int32_t t = msh_load_i32(p + 4 * k);
                if ((rc = node_index(r, (uint64_t)(uint32_t)tag, (uint64_t)(uint32_t)t,
                                     (size_t)(p + 4 * k - r->s.buf), &nodes[k])) < 0)
                    return rc;
            }
            if ((rc = add_element22(r, type, (uint64_t)(uint32_t)tag, phys, elementary, nodes,
                                    nn)) < 0)
                return rc;
            r->s.pos += per;
        }
        done += (uint64_t)n;
    }
    return end_section(r, "$EndElements");
}

static int read_elements22(struct reader *r)
{
    uint32_t nodes[1000];
    uint64_t count, i, tag, node;
    int rc, type, ntags, t, k, nn, tags[2];

    if ((rc = msh_scan_u64(&r->s, &count, "the number of elements")) < 0)
        return rc;
    if (r->s.binary)
        return read_elements22_binary(r, count);
    reserve(r, 0, 0, count, 16); /* "1 2 0 1 2 3\n" is 12 bytes; lines and points are less */
    for (i = 0; i < count; i++) {
        if ((rc = msh_scan_u64(&r->s, &tag, "an element tag")) < 0 ||
            (rc = msh_scan_int(&r->s, &type, "an element type")) < 0)
            return rc;
        if ((nn = element_nodes(r, type, tag, r->s.tok)) < 0)
            return nn;
        if ((rc = msh_scan_int(&r->s, &ntags, "the number of element tags")) < 0)
            return rc;
        if (ntags < 0)
            return msh_scan_error(&r->s, r->s.tok, "element %llu has %d tags",
                                  (unsigned long long)tag, ntags);
        tags[0] = tags[1] = 0;
        for (k = 0; k < ntags; k++) {
            if ((rc = msh_scan_int(&r->s, &t, "an element tag (physical, elementary, ...)")) < 0)
                return rc;
            if (k < 2)
                tags[k] = t;
        }
        for (k = 0; k < nn; k++) {
            if ((rc = msh_scan_u64(&r->s, &node, "a node tag")) < 0 ||
                (rc = node_index(r, tag, node, r->s.tok, &nodes[k])) < 0)
                return rc;
        }
        if ((rc = add_element22(r, type, tag, tags[0], tags[1], nodes, nn)) < 0)
            return rc;
    }
    return end_section(r, "$EndElements");
}

static int finish22(struct reader *r)
{
    size_t i;

    for (i = 0; i < r->nents; i++)
        if (mesh_add_entity(r->m, r->ents[i].dim, r->ents[i].tag, r->ents[i].phys,
                            r->ents[i].nphys) < 0)
            return nomem(r);
    return 0;
}

/* ---- MSH 4.1 ---- */

static int read_entities41(struct reader *r)
{
    static const char *const kind[4] = {"point", "curve", "surface", "volume"};
    uint64_t count[4], j, nphys, nbound, b;
    int dim, rc, tag, bt;
    double x;

    for (dim = 0; dim < 4; dim++)
        if ((rc = rd_size(r, &count[dim], "an entity count")) < 0)
            return rc;
    for (dim = 0; dim < 4; dim++) {
        for (j = 0; j < count[dim]; j++) {
            size_t at;
            int k, ncoord = dim == 0 ? 3 : 6;
            if ((rc = rd_int(r, &tag, "an entity tag")) < 0)
                return rc;
            at = r->s.tok;
            for (k = 0; k < ncoord; k++)
                if ((rc = rd_f64(r, &x, dim ? "a bounding box coordinate" : "a coordinate")) < 0)
                    return rc;
            if ((rc = rd_size(r, &nphys, "the number of physical tags")) < 0)
                return rc;
            if (r->s.binary && nphys > (r->s.len - r->s.pos) / 4)
                return msh_scan_error(&r->s, r->s.tok, "%s %d claims %llu physical tags",
                                      kind[dim], tag, (unsigned long long)nphys);
            for (b = 0; b < nphys; b++) {
                if ((rc = rd_int(r, &bt, "a physical tag")) < 0)
                    return rc;
                if (grow_ibuf(r, (size_t)b + 1) < 0)
                    return nomem(r);
                r->ibuf[b] = bt;
            }
            if (dim > 0) {
                if ((rc = rd_size(r, &nbound, "the number of bounding entities")) < 0)
                    return rc;
                if (r->s.binary && nbound > (r->s.len - r->s.pos) / 4)
                    return msh_scan_error(&r->s, r->s.tok, "%s %d claims %llu bounding entities",
                                          kind[dim], tag, (unsigned long long)nbound);
                for (b = 0; b < nbound; b++)
                    if ((rc = rd_int(r, &bt, "a bounding entity tag")) < 0)
                        return rc;
            }
            rc = msh_tagmap_add(&r->entkeys, entity_key(dim, tag));
            if (rc == 1)
                return msh_scan_error(&r->s, at, "%s %d is defined twice", kind[dim], tag);
            if (rc < 0 || mesh_add_entity(r->m, dim, tag, r->ibuf, (size_t)nphys) < 0)
                return nomem(r);
        }
    }
    return end_section(r, "$EndEntities");
}

static int read_block_header(struct reader *r, int *dim, int *tag, int *third, uint64_t *n,
                             const char *third_what, const char *count_what)
{
    int rc;

    if ((rc = rd_int(r, dim, "an entity dimension")) < 0)
        return rc;
    if (*dim < 0 || *dim > 3)
        return msh_scan_error(&r->s, r->s.tok, "entity dimension %d is not 0..3", *dim);
    if ((rc = rd_int(r, tag, "an entity tag")) < 0 || (rc = rd_int(r, third, third_what)) < 0)
        return rc;
    return rd_size(r, n, count_what);
}

static int read_nodes41(struct reader *r)
{
    uint64_t nblocks, total, minmax, b, n, i, sum = 0;
    size_t start = r->s.pos;
    int rc, dim, tag, param;

    if ((rc = rd_size(r, &nblocks, "the number of node blocks")) < 0 ||
        (rc = rd_size(r, &total, "the number of nodes")) < 0 ||
        (rc = rd_size(r, &minmax, "the minimum node tag")) < 0 ||
        (rc = rd_size(r, &minmax, "the maximum node tag")) < 0)
        return rc;
    for (b = 0; b < nblocks; b++) {
        size_t first = r->m->nnodes, ncoord;
        if ((rc = read_block_header(r, &dim, &tag, &param, &n, "the parametric flag",
                                    "the number of nodes in the block")) < 0)
            return rc;
        if (param != 0 && param != 1)
            return msh_scan_error(&r->s, r->s.tok, "parametric flag %d is neither 0 nor 1", param);
        ncoord = 3 + (param ? (size_t)dim : 0);
        reserve(r, n, r->s.binary ? (size_t)r->szt + 8 * ncoord : 8, 0, 0);
        if (r->s.binary) {
            size_t per = (size_t)r->szt + 8 * ncoord, rem = r->s.len - r->s.pos;
            const char *tags, *xyz;
            double c[3];
            if (n > rem / per)
                return msh_scan_error(&r->s, r->s.pos,
                                      "a block of %llu nodes needs %llu bytes but only %zu remain",
                                      (unsigned long long)n, (unsigned long long)(n * per), rem);
            tags = r->s.buf + r->s.pos;
            xyz = tags + n * (size_t)r->szt;
            for (i = 0; i < n; i++)
                if ((rc = add_node(r, msh_load_szt(tags + i * (size_t)r->szt, r->szt),
                                   (size_t)(tags - r->s.buf) + i * (size_t)r->szt)) < 0)
                    return rc;
            for (i = 0; i < n; i++) {
                memcpy(c, xyz + i * 8 * ncoord, sizeof(c));
                if ((rc = set_xyz(r, first + i, c, (size_t)(xyz - r->s.buf) + i * 8 * ncoord)) < 0)
                    return rc;
            }
            r->s.pos += (size_t)n * per;
        } else {
            uint64_t t;
            double c[3], u;
            size_t k;
            for (i = 0; i < n; i++)
                if ((rc = msh_scan_u64(&r->s, &t, "a node tag")) < 0 ||
                    (rc = add_node(r, t, r->s.tok)) < 0)
                    return rc;
            for (i = 0; i < n; i++) {
                size_t at;
                if ((rc = msh_scan_double(&r->s, &c[0], "an x coordinate")) < 0)
                    return rc;
                at = r->s.tok;
                if ((rc = msh_scan_double(&r->s, &c[1], "a y coordinate")) < 0 ||
                    (rc = msh_scan_double(&r->s, &c[2], "a z coordinate")) < 0)
                    return rc;
                for (k = 3; k < ncoord; k++)
                    if ((rc = msh_scan_double(&r->s, &u, "a parametric coordinate")) < 0)
                        return rc;
                if ((rc = set_xyz(r, first + i, c, at)) < 0)
                    return rc;
            }
        }
        sum += n;
    }
    if (sum != total)
        return msh_scan_error(&r->s, start, "$Nodes says %llu nodes but its blocks hold %llu",
                              (unsigned long long)total, (unsigned long long)sum);
    return end_section(r, "$EndNodes");
}

static int read_elements41(struct reader *r)
{
    uint32_t nodes[1000];
    uint64_t nblocks, total, minmax, b, n, i, sum = 0, tag, t;
    size_t start = r->s.pos;
    int rc, dim, etag, type, nn, k;

    if ((rc = rd_size(r, &nblocks, "the number of element blocks")) < 0 ||
        (rc = rd_size(r, &total, "the number of elements")) < 0 ||
        (rc = rd_size(r, &minmax, "the minimum element tag")) < 0 ||
        (rc = rd_size(r, &minmax, "the maximum element tag")) < 0)
        return rc;
    for (b = 0; b < nblocks; b++) {
        size_t at;
        if ((rc = read_block_header(r, &dim, &etag, &type, &n, "an element type",
                                    "the number of elements in the block")) < 0)
            return rc;
        at = r->s.tok;
        nn = mesh_gmsh_type_nodes(type);
        if (nn <= 0)
            return msh_scan_error(&r->s, at, "unknown element type %d", type);
        if (mesh_gmsh_type_dim(type) != dim)
            return msh_scan_error(&r->s, at,
                                  "element type %d has dimension %d but its block's entity has %d",
                                  type, mesh_gmsh_type_dim(type), dim);
        if (is_surface_type(type))
            reserve(r, 0, 0, n, r->s.binary ? (size_t)r->szt * (1 + (size_t)nn) : 2 * (1 + (size_t)nn));
        if (r->s.binary) {
            const int w = r->szt;
            size_t per = (size_t)w * (1 + (size_t)nn), rem = r->s.len - r->s.pos;
            const char *p = r->s.buf + r->s.pos;
            if (n > rem / per)
                return msh_scan_error(&r->s, r->s.pos,
                                      "a block of %llu elements needs %llu bytes but only %zu remain",
                                      (unsigned long long)n, (unsigned long long)(n * per), rem);
            for (i = 0; i < n; i++, p += per) {
                tag = msh_load_szt(p, w);
                for (k = 0; k < nn; k++) {
                    const char *q = p + (size_t)w * (1 + (size_t)k);
                    int64_t x = msh_tagmap_find(&r->nodes, msh_load_szt(q, w));
                    if (x < 0)
                        return node_index(r, tag, msh_load_szt(q, w), (size_t)(q - r->s.buf),
                                          &nodes[k]);
                    nodes[k] = (uint32_t)x;
                }
                if ((rc = add_element(r, type, tag, etag, nodes, nn)) < 0)
                    return rc;
            }
            r->s.pos += (size_t)n * per;
        } else {
            for (i = 0; i < n; i++) {
                if ((rc = msh_scan_u64(&r->s, &tag, "an element tag")) < 0)
                    return rc;
                for (k = 0; k < nn; k++)
                    if ((rc = msh_scan_u64(&r->s, &t, "a node tag")) < 0 ||
                        (rc = node_index(r, tag, t, r->s.tok, &nodes[k])) < 0)
                        return rc;
                if ((rc = add_element(r, type, tag, etag, nodes, nn)) < 0)
                    return rc;
            }
        }
        sum += n;
    }
    if (sum != total)
        return msh_scan_error(&r->s, start, "$Elements says %llu elements but its blocks hold %llu",
                              (unsigned long long)total, (unsigned long long)sum);
    return end_section(r, "$EndElements");
}

/* ---- the section loop ---- */

static int word_is(const char *w, size_t n, const char *s)
{
    return strlen(s) == n && !memcmp(w, s, n);
}

static int read_sections(struct reader *r)
{
    const char *w;
    size_t n, at;
    int rc;

    while (msh_scan_more(&r->s)) {
        if ((rc = msh_scan_word(&r->s, &w, &n, "a section")) < 0)
            return rc;
        at = r->s.tok;
        if (w[0] != '$' || n < 2)
            return msh_scan_error(&r->s, at, "expected a section header such as $Nodes, found "
                                  "'%.*s'", (int)(n < 24 ? n : 24), w);
        if (!r->version) {
            if (!word_is(w, n, "$MeshFormat"))
                return msh_scan_error(&r->s, at, "expected $MeshFormat first, found '%.*s'",
                                      (int)(n < 24 ? n : 24), w);
            rc = read_format(r);
        } else if (word_is(w, n, "$MeshFormat")) {
            return msh_scan_error(&r->s, at, "second $MeshFormat section");
        } else if (word_is(w, n, "$PhysicalNames")) {
            rc = read_physical_names(r);
        } else if (word_is(w, n, "$Nodes")) {
            if ((rc = msh_scan_eol(&r->s)) < 0)
                return rc;
            rc = r->version == 2 ? read_nodes22(r) : read_nodes41(r);
        } else if (word_is(w, n, "$Elements")) {
            if ((rc = msh_scan_eol(&r->s)) < 0)
                return rc;
            rc = r->version == 2 ? read_elements22(r) : read_elements41(r);
        } else if (r->version == 4 && word_is(w, n, "$Entities")) {
            if ((rc = msh_scan_eol(&r->s)) < 0)
                return rc;
            rc = read_entities41(r);
        } else if (word_is(w, n, "$End") || (n > 4 && !memcmp(w, "$End", 4))) {
            return msh_scan_error(&r->s, at, "'%.*s' closes a section that was not opened",
                                  (int)(n < 40 ? n : 40), w);
        } else {
            /* $Comments, $NodeData, $Periodic, $PartitionedEntities, $GhostElements, ... */
            rc = skip_section(r, w, n, at);
        }
        if (rc < 0)
            return rc;
    }
    if (!r->version)
        return msh_scan_error(&r->s, r->s.pos, "no $MeshFormat section: not an MSH file");
    return r->version == 2 ? finish22(r) : 0;
}

int msh_read_buffer(const char *buf, size_t len, const char *name, struct mesh *out, char *err,
                    size_t errlen)
{
    struct reader r;
    size_t i;
    int rc;

    memset(&r, 0, sizeof(r));
    mesh_init(out);
    if (err && errlen)
        err[0] = 0;
    msh_scan_init(&r.s, buf ? buf : "", buf ? len : 0, name, err, errlen);
    r.m = out;
    msh_tagmap_init(&r.nodes);
    msh_tagmap_init(&r.entkeys);
    rc = read_sections(&r);
    msh_tagmap_free(&r.nodes);
    msh_tagmap_free(&r.entkeys);
    for (i = 0; i < r.nents; i++)
        free(r.ents[i].phys);
    free(r.ents);
    free(r.dedupe);
    free(r.ibuf);
    if (rc < 0)
        mesh_free(out);
    return rc;
}

int msh_read_file(const char *path, struct mesh *out, char *err, size_t errlen)
{
    struct stat st;
    char *buf = NULL;
    size_t len = 0, cap;
    int fd, rc;

    mesh_init(out);
    fd = open(path, O_RDONLY);
    if (fd < 0 || fstat(fd, &st) < 0) {
        if (err && errlen)
            snprintf(err, errlen, "%s: cannot open: %s", path, strerror(errno));
        if (fd >= 0)
            close(fd);
        return MESH_EIO;
    }
    /* One allocation for a regular file; pipes and the like grow by doubling. */
    cap = S_ISREG(st.st_mode) && st.st_size > 0 ? (size_t)st.st_size + 1 : 65536;
    buf = malloc(cap);
    if (buf)
        advise_huge(buf, cap);
    if (!buf) {
        rc = MESH_ENOMEM;
        if (err && errlen)
            snprintf(err, errlen, "%s: out of memory for %zu bytes", path, cap);
        goto out;
    }
    for (;;) {
        ssize_t got;
        if (len == cap) {
            char *nb = cap <= SIZE_MAX / 2 ? realloc(buf, cap * 2) : NULL;
            if (!nb) {
                rc = MESH_ENOMEM;
                if (err && errlen)
                    snprintf(err, errlen, "%s: out of memory", path);
                goto out;
            }
            buf = nb;
            cap *= 2;
        }
        got = read(fd, buf + len, cap - len);
        if (got < 0 && errno == EINTR)
            continue;
        if (got < 0) {
            rc = MESH_EIO;
            if (err && errlen)
                snprintf(err, errlen, "%s: read failed: %s", path, strerror(errno));
            goto out;
        }
        if (got == 0)
            break;
        len += (size_t)got;
    }
    rc = msh_read_buffer(buf, len, path, out, err, errlen);
out:
    free(buf);
    close(fd);
    return rc;
}
