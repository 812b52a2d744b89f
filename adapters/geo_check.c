/* geo_check.c: the untrusted-.geo check (rules and their reasons in adapters/PROTOCOL.md).
 *
 * Works on tokens, never on raw text, so a keyword inside a comment or a string does not
 * trigger and splitting a word across a comment does not hide one (Gmsh's lexer would not join
 * the pieces either). Gmsh has no string-to-code evaluation, so a command name must appear as
 * an identifier token; the few constructs that build names from strings are refused.
 */
#include "geo_check.h"

#include <stdio.h>
#include <string.h>

enum geo_tok { TOK_END, TOK_IDENT, TOK_STRING, TOK_NUMBER, TOK_PUNCT };

struct geo_token {
    enum geo_tok kind;
    const char *start;
    size_t len;
    int line;
};

struct geo_lexer {
    const char *p, *end;
    int line;
    char *err;
    size_t errlen;
};

static int is_ident_start(int c)
{
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_';
}

static int is_ident_char(int c)
{
    return is_ident_start(c) || (c >= '0' && c <= '9');
}

/* Next token, skipping blanks and comments. Returns 0, or GEO_CHECK_REFUSED for a comment or
 * string that never ends (Gmsh would report it and keep going with whatever it parsed). */
static int geo_next(struct geo_lexer *lx, struct geo_token *t)
{
    for (;;) {
        while (lx->p < lx->end && (*lx->p == ' ' || *lx->p == '\t' || *lx->p == '\n' ||
                                   *lx->p == '\r' || *lx->p == '\f' || *lx->p == '\v')) {
            if (*lx->p == '\n')
                lx->line++;
            lx->p++;
        }
        if (lx->end - lx->p >= 2 && lx->p[0] == '/' && lx->p[1] == '/') {
            while (lx->p < lx->end && *lx->p != '\n')
                lx->p++;
            continue;
        }
        if (lx->end - lx->p >= 2 && lx->p[0] == '/' && lx->p[1] == '*') {
            int line = lx->line;
            lx->p += 2;
            while (lx->p < lx->end && !(lx->end - lx->p >= 2 && lx->p[0] == '*' && lx->p[1] == '/')) {
                if (*lx->p == '\n')
                    lx->line++;
                lx->p++;
            }
            if (lx->p >= lx->end) {
                snprintf(lx->err, lx->errlen, "line %d: comment never ends", line);
                return GEO_CHECK_REFUSED;
            }
            lx->p += 2;
            continue;
        }
        break;
    }
    t->start = lx->p;
    t->line = lx->line;
    if (lx->p >= lx->end) {
        t->kind = TOK_END;
        t->len = 0;
        return 0;
    }
    int c = (unsigned char)*lx->p;
    if (c == '"' || c == '\'') {
        /* As Gmsh's parsestring(): no escapes, the same quote ends it, newlines allowed. */
        lx->p++;
        while (lx->p < lx->end && *lx->p != c) {
            if (*lx->p == '\n')
                lx->line++;
            lx->p++;
        }
        if (lx->p >= lx->end) {
            snprintf(lx->err, lx->errlen, "line %d: string never ends", t->line);
            return GEO_CHECK_REFUSED;
        }
        lx->p++;
        t->kind = TOK_STRING;
    } else if (is_ident_start(c)) {
        while (lx->p < lx->end && is_ident_char((unsigned char)*lx->p))
            lx->p++;
        t->kind = TOK_IDENT;
    } else if ((c >= '0' && c <= '9') || (c == '.' && lx->end - lx->p >= 2 && lx->p[1] >= '0' &&
                                          lx->p[1] <= '9')) {
        /* Digits, dots and exponents; "1e5" and "2.5E-3". An identifier cannot start here. */
        while (lx->p < lx->end &&
               ((*lx->p >= '0' && *lx->p <= '9') || *lx->p == '.' || *lx->p == 'e' ||
                *lx->p == 'E' ||
                ((*lx->p == '-' || *lx->p == '+') && (lx->p[-1] == 'e' || lx->p[-1] == 'E'))))
            lx->p++;
        t->kind = TOK_NUMBER;
    } else {
        /* ">>" matters (Printf redirection); other two-character operators are irrelevant. */
        if (c == '>' && lx->end - lx->p >= 2 && lx->p[1] == '>')
            lx->p += 2;
        else
            lx->p++;
        t->kind = TOK_PUNCT;
    }
    t->len = (size_t)(lx->p - t->start);
    return 0;
}

static int tok_is(const struct geo_token *t, const char *s)
{
    return t->len == strlen(s) && memcmp(t->start, s, t->len) == 0;
}

static int tok_punct(const struct geo_token *t, char c)
{
    return t->kind == TOK_PUNCT && t->len == 1 && t->start[0] == c;
}

/* Identifiers refused wherever they appear, with why. */
struct geo_refusal {
    const char *word;
    const char *why;
};

static const struct geo_refusal geo_refused[] = {
    {"SystemCall", "runs a shell command"},
    {"NonBlockingSystemCall", "runs a shell command"},
    {"System", "runs a shell command"},
    {"OnelabRun", "starts an external program"},
    {"OnelabAction", "drives external ONELAB clients"},
    {"SendToServer", "sends data to an external server"},
    {"Include", "reads another file"},
    {"Merge", "reads another file"},
    {"MergeWithBoundingBox", "reads another file"},
    {"ShapeFromFile", "reads another file"},
    {"ListFromFile", "reads another file"},
    {"FileExists", "probes the file system"},
    {"GetEnv", "reads the environment"},
    {"Save", "writes a file"},
    {"Print", "writes a file"},
    {"CreateDir", "creates a folder"},
    {"DeleteFile", "deletes a file"},
    {"RenameFile", "renames a file"},
    {"Exit", "stops the mesher process"},
    {"Abort", "stops the mesher process"},
    {"Sleep", "blocks the mesher process"},
    {"GetValue", "asks for interactive input"},
    {"GetStringValue", "asks for interactive input"},
    {"Plugin", "runs a post-processing plugin (some read or write files)"},
    {"NewModel", "changes the model the adapter meshes"},
    {"SetName", "changes the model the adapter meshes"},
    {"StringToName", "builds names from strings, which this check could not read"},
    {"S2N", "builds names from strings, which this check could not read"},
    {"OptimizeMesh", "runs a meshing step outside the adapter's limits"},
    {"RefineMesh", "runs a meshing step outside the adapter's limits"},
    {"AdaptMesh", "runs a meshing step outside the adapter's limits"},
    {"SetOrder", "runs a meshing step outside the adapter's limits"},
    {"PartitionMesh", "runs a meshing step outside the adapter's limits"},
    {"Remesh", "runs a meshing step outside the adapter's limits"},
    {"RelocateMesh", "runs a meshing step outside the adapter's limits"},
    {"CreateTopology", "runs a meshing step outside the adapter's limits"},
    {"Homology", "runs a mesh computation outside the adapter's limits"},
    {"Cohomology", "runs a mesh computation outside the adapter's limits"},
    {"Betti", "runs a mesh computation outside the adapter's limits"},
};

/* Words that may be followed by a string without being a command of the
 * `Name "string";` family (Include, Save, CreateDir, ... all have that shape). */
static const char *const geo_string_ok[] = {
    "SetFactory", "Show", "Hide", "View", "Call", "Printf", "Error", "Warning", "Physical",
    "Point", "Curve", "Line", "Surface", "Volume", "Macro", "Function", "Struct", "Color",
};

/* Functions whose value is a string: a command can take its argument from them. */
static const char *const geo_string_funcs[] = {
    "StrCat", "Sprintf", "Str", "StrPrefix", "StrRelative", "StrSub", "StrReplace",
    "StrChoice", "UpperCase", "LowerCase", "LowerCaseIn", "AbsolutePath", "DirName",
    "CurrentDirectory", "CurrentDir", "NameToString", "N2S", "GetString", "GetForcedStr",
    "Today", "GmshExecutableName", "FixRelativePath", "DefineString",
};

/* The only General.* options a model may set: none of them touches files or processes. */
static const char *const geo_general_ok[] = {"ExpertMode", "Terminal", "Verbosity", "Tolerance"};

/* Option categories whose settings can name programs, files or servers. */
static const char *const geo_category_refused[] = {"General", "Solver", "PostProcessing"};

static const char *const geo_booleans[] = {
    "BooleanUnion", "BooleanIntersection", "BooleanDifference", "BooleanFragments",
    "BooleanSection", "BooleanCoherence", "BooleanCommon", "BooleanCut", "BooleanFuse",
};

#define GEO_LEN(a) (sizeof(a) / sizeof((a)[0]))

static int tok_in(const struct geo_token *t, const char *const *words, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (tok_is(t, words[i]))
            return 1;
    return 0;
}

static int tok_is_assign(const struct geo_token *t, const struct geo_token *next)
{
    if (t->kind != TOK_PUNCT || t->len != 1)
        return 0;
    char c = t->start[0];
    if (c == '=')
        return !tok_punct(next, '='); /* "==" is a comparison */
    if (c == '+' || c == '-')
        return tok_punct(next, '=') || tok_punct(next, c); /* += -= ++ -- */
    if (c == '*' || c == '/')
        return tok_punct(next, '=');
    return 0;
}

enum brace_kind { BRACE_OTHER, BRACE_BOOL_OBJECT, BRACE_BOOL_TOOL };

#define GEO_MAX_DEPTH 256
/* Look-ahead window: option assignments such as General.Color.Background = ... need 6. */
#define GEO_WINDOW 8

struct geo_state {
    struct geo_lexer lx;
    struct geo_token w[GEO_WINDOW]; /* w[0] is the current token */
    int eof_seen;
};

static int geo_shift(struct geo_state *s)
{
    memmove(&s->w[0], &s->w[1], sizeof s->w[0] * (GEO_WINDOW - 1));
    struct geo_token *last = &s->w[GEO_WINDOW - 1];
    if (s->eof_seen) {
        *last = s->w[GEO_WINDOW - 2];
        last->kind = TOK_END;
        return 0;
    }
    int rc = geo_next(&s->lx, last);
    if (rc == 0 && last->kind == TOK_END)
        s->eof_seen = 1;
    return rc;
}

static int refuse(char *err, size_t errlen, const struct geo_token *t, const char *why)
{
    snprintf(err, errlen, "line %d: %.*s %s; not allowed in a .geo (submit STEP, BREP or IGES "
             "data instead)", t->line, (int)(t->len > 64 ? 64 : t->len), t->start, why);
    return GEO_CHECK_REFUSED;
}

int geo_check(const char *text, size_t len, char *err, size_t errlen)
{
    struct geo_state s;
    memset(&s, 0, sizeof s);
    s.lx = (struct geo_lexer){text, text + len, 1, err, errlen};
    for (int i = 0; i < GEO_WINDOW; i++) {
        if (geo_shift(&s) != 0)
            return GEO_CHECK_REFUSED;
    }

    enum brace_kind stack[GEO_MAX_DEPTH];
    int depth = 0;        /* braces */
    int brackets = 0;     /* [ ] : ONELAB attribute lists live there */
    int parens = 0;
    int printf_parens = -1; /* paren depth outside the innermost open Printf( ... ) */
    int printf_closed = 0;  /* the previous token closed a Printf argument list */
    struct geo_token prev = {TOK_END, "", 0, 1};
    enum brace_kind last_closed = BRACE_OTHER;

    struct geo_token printf_tok = prev;

    while (s.w[0].kind != TOK_END) {
        const struct geo_token *t = &s.w[0], *n1 = &s.w[1], *n2 = &s.w[2];

        if (printf_closed) {
            printf_closed = 0;
            if (t->kind == TOK_PUNCT && (tok_is(t, ">") || tok_is(t, ">>")))
                return refuse(err, errlen, &printf_tok, "output redirected with > or >> "
                              "writes a file");
        }

        if (t->kind == TOK_IDENT) {
            for (size_t i = 0; i < GEO_LEN(geo_refused); i++)
                if (tok_is(t, geo_refused[i].word))
                    return refuse(err, errlen, t, geo_refused[i].why);

            if (tok_is(t, "Delete")) {
                /* `Delete { Point{1}; }` and `Recursive Delete {...}` only remove entities of
                 * the model; `Delete;` inside a boolean operation's braces drops its inputs.
                 * Every other form (Delete Model, Delete Options, ...) is refused. */
                int entity_delete = tok_punct(n1, '{');
                int boolean_delete = tok_punct(n1, ';') && depth > 0 &&
                                     stack[depth - 1] != BRACE_OTHER;
                if (!entity_delete && !boolean_delete)
                    return refuse(err, errlen, t, "outside an entity list or a boolean "
                                  "operation resets state beyond the model");
            }

            /* `Mesh 2;` meshes during loading, outside every limit; `Mesh.X` is an option. */
            if (tok_is(t, "Mesh") && !tok_punct(n1, '.') && !tok_is(&prev, "Background"))
                return refuse(err, errlen, t, "as a command meshes outside the adapter's limits");

            if (tok_in(t, geo_category_refused, GEO_LEN(geo_category_refused)) &&
                (tok_punct(n1, '.') || tok_punct(n1, '['))) {
                /* An assignment to an option of the category: General.X = ..., General.A.B
                 * += ..., Solver.Executable0 = ... Reading an option is harmless. */
                int k = 1;
                if (tok_punct(&s.w[k], '[')) {
                    while (k < GEO_WINDOW - 1 && !tok_punct(&s.w[k], ']'))
                        k++;
                    k++;
                }
                int assigns = 0;
                const struct geo_token *name = NULL;
                while (k + 2 < GEO_WINDOW && tok_punct(&s.w[k], '.') &&
                       s.w[k + 1].kind == TOK_IDENT) {
                    if (!name)
                        name = &s.w[k + 1];
                    k += 2;
                }
                if (k + 1 < GEO_WINDOW && tok_is_assign(&s.w[k], &s.w[k + 1]))
                    assigns = 1;
                else if (k + 1 >= GEO_WINDOW)
                    assigns = 1; /* too long to see the end: refuse rather than guess */
                int allowed = tok_is(t, "General") && name &&
                              tok_in(name, geo_general_ok, GEO_LEN(geo_general_ok)) &&
                              k == 3; /* General.Name only, not General.Name.Sub */
                if (assigns && !allowed)
                    return refuse(err, errlen, t, "options can name programs and files");
            }

            if (tok_is(t, "Printf") && tok_punct(n1, '(')) {
                printf_parens = parens;
                printf_tok = *t;
            }

            /* The generic command shape `Name "string";` / `Name StrCat(...);`. */
            if (brackets == 0 && !tok_in(t, geo_string_ok, GEO_LEN(geo_string_ok)) &&
                (n1->kind == TOK_STRING ||
                 (n1->kind == TOK_IDENT &&
                  tok_in(n1, geo_string_funcs, GEO_LEN(geo_string_funcs)) &&
                  (tok_punct(n2, '(') || tok_punct(n2, '['))))) {
                if (!tok_in(&prev, geo_string_ok, GEO_LEN(geo_string_ok)))
                    return refuse(err, errlen, t, "is an unknown command taking a string "
                                  "(commands of that shape read or write files)");
            }
        } else if (t->kind == TOK_PUNCT && t->len == 1) {
            switch (t->start[0]) {
            case '{': {
                enum brace_kind k = BRACE_OTHER;
                if (prev.kind == TOK_IDENT && tok_in(&prev, geo_booleans, GEO_LEN(geo_booleans)))
                    k = BRACE_BOOL_OBJECT;
                else if (tok_punct(&prev, '}') && last_closed == BRACE_BOOL_OBJECT)
                    k = BRACE_BOOL_TOOL;
                if (depth >= GEO_MAX_DEPTH) {
                    snprintf(err, errlen, "line %d: braces nested deeper than %d", t->line,
                             GEO_MAX_DEPTH);
                    return GEO_CHECK_REFUSED;
                }
                stack[depth++] = k;
                break;
            }
            case '}':
                last_closed = depth > 0 ? stack[--depth] : BRACE_OTHER;
                break;
            case '[':
                brackets++;
                break;
            case ']':
                if (brackets > 0)
                    brackets--;
                break;
            case '(':
                parens++;
                break;
            case ')':
                if (parens > 0)
                    parens--;
                if (printf_parens >= 0 && parens == printf_parens) {
                    printf_parens = -1;
                    printf_closed = 1;
                }
                break;
            default:
                break;
            }
        }
        prev = s.w[0];
        if (geo_shift(&s) != 0)
            return GEO_CHECK_REFUSED;
    }
    return 0;
}
