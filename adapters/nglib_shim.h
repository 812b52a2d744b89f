/* nglib_shim.h: the C face of nglib (netgen's C++-only library), for adapters/netgen.c.
 *
 * Only what the 2D mesher needs: load an .in2d spline geometry, mesh it with the meshing
 * parameters nglib really hands to its 2D mesher, read the mesh back. Every function catches
 * every C++ exception; none lets one reach C. Indices are nglib's own: 1-based.
 */
#ifndef ADAPTERS_NGLIB_SHIM_H
#define ADAPTERS_NGLIB_SHIM_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct ngshim_geometry ngshim_geometry;
typedef struct ngshim_mesh ngshim_mesh;

/* The members of nglib's Ng_Meshing_Parameters that its Transfer_Parameters() copies into the
 * netgen parameters that MeshFromSpline2D() reads (checked against netgen 6.2.1905's nglib.cpp
 * and genmesh2d.cpp). `fineness` and `closeedge*` are not transferred at all; `second_order`,
 * `optsteps_3d` and the invert/check flags are transferred but the 2D mesher does not read
 * them. */
struct ngshim_params {
    double maxh;             /* global maximum element size */
    double minh;             /* global minimum element size */
    double grading;          /* how fast the size may grow away from a small feature, 0..1 */
    double elementsperedge;  /* segments per geometry edge at least (mparam.segmentsperedge) */
    double elementspercurve; /* elements per curvature radius (mparam.curvaturesafety) */
    int quad_dominated;      /* 1: quadrilateral meshing rules (mparam.quad) */
    int optsteps_2d;         /* smoothing/swapping passes after meshing (mparam.optsteps2d) */
};

/* Makes netgen quiet and keeps its output off stdout (stdout is the worker's protocol channel):
 * netgen's message streams go to stderr, its message level is set to `verbosity` (0: silent;
 * netgen's own default is 5), its debug stream `testout` is discarded, and std::cout, which
 * Ng_GenerateMesh_2D() writes a summary line to directly, is discarded too (verbosity 0) or
 * rebound to stderr's buffer.
 * Call once before anything else. Returns 0 or -1 with a message in err. */
int ngshim_init(int verbosity, char *err, size_t errlen);
void ngshim_exit(void);

/* The version of the nglib actually loaded ("6.2.1905"), read from the real name of the shared
 * object that holds nglib (nglib has no version call); "unknown" if it cannot be told. */
void ngshim_version(char *buf, size_t len);

/* Fills p with the defaults of nglib's own Ng_Meshing_Parameters constructor. */
void ngshim_defaults(struct ngshim_params *p);

/* Loads a netgen 2D spline geometry (.in2d). netgen's reader trusts its input (fixed buffers,
 * unchecked point numbers, endless loops at some ends of file): pass only a file that has been
 * validated. Returns 0 and a new geometry in *out (free with ngshim_geometry_free), or -1 with a
 * message naming the file. */
int ngshim_geometry_load(const char *path, ngshim_geometry **out, char *err, size_t errlen);
void ngshim_geometry_free(ngshim_geometry *g);

/* Meshes g with p (every other meshing parameter at nglib's default). netgen keeps its meshing
 * parameters in one global, which this call overwrites whole each time, so a result does not
 * depend on the calls before it. Returns 0 and a new mesh in *out (free with ngshim_mesh_free),
 * or -1 with netgen's reason. */
int ngshim_mesh_generate(ngshim_geometry *g, const struct ngshim_params *p, ngshim_mesh **out,
                         char *err, size_t errlen);
void ngshim_mesh_free(ngshim_mesh *m);

int ngshim_mesh_npoints(ngshim_mesh *m);
int ngshim_mesh_nelems(ngshim_mesh *m);
int ngshim_mesh_nsegments(ngshim_mesh *m);

/* Point i (1..npoints): x, y. Returns 0 or -1 for an index out of range. */
int ngshim_mesh_point(ngshim_mesh *m, int i, double xy[2]);

/* nglib's Ng_Surface_Element_Type values. */
enum ngshim_elem_type {
    NGSHIM_TRIG = 1,
    NGSHIM_QUAD = 2,
    NGSHIM_TRIG6 = 3,
    NGSHIM_QUAD6 = 4,
    NGSHIM_QUAD8 = 5,
};
#define NGSHIM_ELEM_MAX_NODES 8

/* Element i (1..nelems): its point numbers (1-based) into nodes[NGSHIM_ELEM_MAX_NODES], its
 * number of nodes, and the domain (material number of the .in2d file) it belongs to. Returns
 * the enum ngshim_elem_type, or -1 for an index out of range. */
int ngshim_mesh_elem(ngshim_mesh *m, int i, int nodes[NGSHIM_ELEM_MAX_NODES], int *nnodes,
                     int *domain);

/* Boundary segment i (1..nsegments): its two point numbers and the number of the geometry
 * segment (line of the .in2d `segments` section) it lies on. Returns 0 or -1. */
int ngshim_mesh_segment(ngshim_mesh *m, int i, int nodes[2], int *edge);

#ifdef __cplusplus
}
#endif

#endif
