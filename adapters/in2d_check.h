/* in2d_check.h: reads a netgen 2D spline geometry (.in2d) strictly and writes the copy of it
 * that netgen's own reader is given.
 *
 * netgen's splinecurves2dv2 reader trusts its input, so the netgen adapter never lets it read a
 * submitted file (see in2d_check.c for what goes wrong and which subset is accepted). This
 * module knows the file format and the shape rules netgen needs (closed, counter-clockwise
 * domain boundaries); it knows nothing of nglib or of meshing.
 */
#ifndef ADAPTERS_IN2D_CHECK_H
#define ADAPTERS_IN2D_CHECK_H

#include <stddef.h>
#include <stdio.h>

/* Checks the .in2d file at `path` and, if it is acceptable, writes its canonical form to `out`
 * (borrowed, opened for writing; not closed). Returns 0, or a negative code (MESH_EINVAL for a
 * bad file, MESH_EIO, MESH_ENOMEM) with a message in err that names the file and, where there is
 * one, the line: "plate.in2d line 12: segment 3 references point 7, which is not defined". */
int in2d_check(const char *path, FILE *out, char *err, size_t errlen);

#endif
