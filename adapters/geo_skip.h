/* geo_skip.h: Gmsh 4.8's raw character scans, emulated for the .geo check (geo_check.c).
 *
 * Gmsh skips a false If branch, the rest of an If after a true branch, an empty For loop and
 * a Macro body by scanning raw characters for a keyword instead of lexing tokens. These
 * functions run the same scans over a text in memory and say where Gmsh's lexer would
 * resume; whether that place is safe is the caller's question.
 */
#ifndef ADAPTERS_GEO_SKIP_H
#define ADAPTERS_GEO_SKIP_H

#include <stddef.h>

/* Gmsh's parsestring() copies into char[1024]: a longer string ends after this many
 * characters and the rest of it is lexed as code. */
#define GEO_SKIP_STRING_MAX 1023

/* The scan reached the end of the text: nothing after it runs. */
#define GEO_SKIP_EOF ((size_t)-1)

/* One scan's cursor. Set text, len, pos (where Gmsh starts the scan: just after the token
 * that triggers it) and budget; eof and exhausted start at 0. Borrows text and budget. */
struct geo_skip {
    const char *text;
    size_t len, pos;
    int eof;        /* sticky, as feof(yyin) */
    size_t *budget; /* characters all scans may still read: bounds nested blocks */
    int exhausted;  /* the budget ran out: the scan's end is unknown */
};

/* Gmsh's skip(skip, until): skip("If", "EndIf") after a true branch, skip("For", "EndFor")
 * for an empty loop, skip(NULL, "Return") for a Macro body. Strings and comments are skipped
 * as Gmsh skips them. Returns the offset where Gmsh's lexer resumes, or GEO_SKIP_EOF (also
 * when the budget runs out; `exhausted` tells which). */
size_t geo_skip_until(struct geo_skip *r, const char *skip, const char *until);

/* Gmsh's skipTest("If", "EndIf", "ElseIf", 4, ...) for a false If or ElseIf branch: to the
 * next ElseIf (Gmsh resumes on it), Else (after it) or EndIf of the same level. It skips
 * comments but not strings. Returns as geo_skip_until(). */
size_t geo_skip_test(struct geo_skip *r);

#endif
