/* gmsh_area.h: what the Gmsh adapter does for area jobs (proto/PROTOCOL.md, "Area jobs"): the
 * model's topology for the plan, and one area alone with its boundary's node counts fixed. */
#ifndef ADAPTERS_GMSH_AREA_H
#define ADAPTERS_GMSH_AREA_H

#include <stddef.h>

#include <jansson.h>

/* The current model's topology (adapters/PROTOCOL.md, inspect's "topology"); NULL (and no
 * topology reported) for a model past the bounds or on a Gmsh error. */
json_t *gmsh_topology(void);

/* adapter.h's restrict_area. */
int gmsh_restrict_area(void *handle, const json_t *area, const json_t *params, char *err,
                       size_t errlen);

/* Gmsh's last error after `what` into err (gmsh.c). */
void gmsh_last_error(char *err, size_t errlen, const char *what);

#endif
