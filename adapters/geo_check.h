/* geo_check.h: refuses a Gmsh .geo script that could act outside the model it describes.
 *
 * A .geo file is a program: it can run shell commands, read and write files, stop the process
 * or block it. This module tokenizes a script the way Gmsh's lexer does (comments, both string
 * quotes, identifiers, numbers), follows the places where Gmsh 4.8 scans raw characters or
 * jumps (false If branches, Macro bodies, For loops), and refuses the commands listed in
 * adapters/PROTOCOL.md ("Security of .geo"). It does not evaluate anything and does not judge
 * whether the model is valid: Gmsh does that after the check has passed.
 */
#ifndef ADAPTERS_GEO_CHECK_H
#define ADAPTERS_GEO_CHECK_H

#include <stddef.h>

#define GEO_CHECK_REFUSED (-1)

/* Checks `len` bytes of .geo text (NUL bytes included: they are refused). Returns 0 when the
 * script only describes a model, or GEO_CHECK_REFUSED with a message naming the line and the
 * keyword ("line 3: SystemCall runs a shell command") in err; also when memory for the check
 * runs out (it allocates len / 8 bytes and frees them before returning). */
int geo_check(const char *text, size_t len, char *err, size_t errlen);

#endif
