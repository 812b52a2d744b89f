/* msh_read.h: what the MSH reader's files share: msh_read.c (file loading, the section loop,
 * version-independent sections), msh_read22.c (MSH 2.2) and msh_read41.c (MSH 4.1). Private to
 * the reader; msh.h is its public face.
 */
#ifndef MESH_MSH_READ_H
#define MESH_MSH_READ_H

#include <stddef.h>
#include <stdint.h>

#include "mesh.h"
#include "msh_scan.h"
#include "msh_tagmap.h"

/* An entity of a 2.2 file, gathered from its elements' tags. */
struct ent22 {
    int dim;
    int32_t tag;
    int *phys; /* owned */
    size_t nphys, cap;
};

struct msh_reader {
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

static inline uint64_t msh_rd_entity_key(int dim, int32_t tag)
{
    return ((uint64_t)(uint32_t)dim << 32) | (uint32_t)tag;
}


/* Every function below returns 0 or a negative MESH_E* code with r->s.err filled in. */

/* Reports MESH_ENOMEM at the current token. */
int msh_rd_nomem(struct msh_reader *r);
/* Requires the section's end marker ("$EndNodes") next. */
int msh_rd_end(struct msh_reader *r, const char *end);
/* Reserves room for counts the file announces, capped by what the remaining bytes can hold. */
void msh_rd_reserve(struct msh_reader *r, uint64_t nodes, size_t node_bytes, uint64_t elems,
                    size_t elem_bytes);
/* Appends node `tag` (coordinates 0 until msh_rd_set_xyz); duplicate tags are an error at `at`. */
int msh_rd_add_node(struct msh_reader *r, uint64_t tag, size_t at);
int msh_rd_set_xyz(struct msh_reader *r, size_t index, const double *xyz, size_t at);
/* Index of node tag `node` used by element `elem`; an undefined node is an error at `at`. */
int msh_rd_node_index(struct msh_reader *r, uint64_t elem, uint64_t node, size_t at,
                      uint32_t *idx);
int msh_rd_is_surface(int type);
/* Appends a resolved element: surface types to mesh elems, the rest to mesh others. */
int msh_rd_add_element(struct msh_reader *r, int type, uint64_t tag, int32_t entity,
                       const uint32_t *nodes, int nn);
/* Node count of `type` (> 0) or an "unknown element type" error naming element `tag`. */
int msh_rd_element_nodes(struct msh_reader *r, int type, uint64_t tag, size_t at);

/* Section bodies, called after the header line "$Nodes" etc. has been consumed. */
int msh_read22_nodes(struct msh_reader *r);
int msh_read22_elements(struct msh_reader *r);
int msh_read22_finish(struct msh_reader *r); /* entities gathered from element tags */
int msh_read41_entities(struct msh_reader *r);
int msh_read41_nodes(struct msh_reader *r);
int msh_read41_elements(struct msh_reader *r);

#endif
