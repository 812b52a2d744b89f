/* geo_check.c: the untrusted-.geo check (rules and their reasons in adapters/PROTOCOL.md).
 *
 * Works on tokens, never on raw text, so a keyword inside a comment or a string does not
 * trigger and splitting a word across a comment does not hide one (Gmsh's lexer would not join
 * the pieces either). Gmsh has no string-to-code evaluation, so a command name must appear as
 * an identifier token; the few constructs that build names from strings are refused.
 *
 * Every token is checked whatever the control flow, so the check holds as long as Gmsh reads
 * the same tokens. Gmsh 4.8 departs from its own lexer in a few places: it skips false If
 * branches, empty For loops and Macro bodies by scanning raw characters, and For, Call and
 * Return jump to saved file positions. The first pass maps where a token may start; the
 * second emulates each of those scans and jumps and refuses the script when Gmsh would land
 * anywhere else (inside a string, a comment or a name), where it would read text as code that
 * this check read as data.
 */
#include "geo_check.h"
#include "geo_lex.h"
#include "geo_skip.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- the token-level checks (tokens: geo_lex.c) ---- */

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
    {"SetNumber", "writes ONELAB parameters shared with other programs"},
    {"SetString", "writes ONELAB parameters shared with other programs"},
    {"SendToServer", "sends data to an external server"},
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
    /* Size field types (Field[n] = ...): these two reach outside the model when meshed. */
    {"ExternalProcess", "as a size field runs a program"},
    {"Structured", "as a size field reads another file (its FileName)"},
};

/* The commands that read another file by name. Outside a bundle they are refused ("reads
 * another file"); in one they may name a file of the bundle by a literal string. Include
 * parses the file as a script whatever it is called; the others read it by its format
 * (Merge of a file Gmsh does not take for data parses it too: geo_bundle.c). */
struct geo_file_word {
    const char *word;
    int reads;
};

static const struct geo_file_word geo_file_words[] = {
    {"Include", GEO_READS_SCRIPT},
    {"Merge", GEO_READS_FILE},
    {"MergeWithBoundingBox", GEO_READS_FILE},
    {"ShapeFromFile", GEO_READS_FILE},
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

/* The only General.* options a model may set: none of them touches files or processes (the
 * view angles only move the camera of a GUI that a worker does not have). */
static const char *const geo_general_ok[] = {
    "ExpertMode", "Terminal", "Verbosity", "Tolerance",
    "Trackball", "RotationX", "RotationY", "RotationZ",
};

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
/* The characters all raw scans may read together, whatever the script's size (geo_check). */
#define GEO_RAW_MAX ((size_t)64 << 20)
/* Look-ahead window: option assignments such as General.Color.Background = ... need 6. */
#define GEO_WINDOW 8

struct geo_state {
    const char *text;
    size_t len;
    const uint8_t *inside; /* from the first pass */
    struct geo_runs runs;  /* long comments (first pass) and long skips (second pass) */
    size_t line_start, line_end; /* the line geo_check_jump() measured last */
    int line_valid;
    size_t raw_budget;
    struct geo_lexer lx;
    struct geo_token w[GEO_WINDOW]; /* w[0] is the current token */
    int eof_seen;
    const char *const *names; /* the bundle's other files; NULL: not a bundle */
    size_t nnames;
    unsigned char *reads;     /* per name: GEO_READS_* seen (NULL: not recorded) */
    char *err;
    size_t errlen;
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
    return geo_refuse_line(err, errlen, t->line, "%.*s %s", (int)(t->len > 64 ? 64 : t->len),
                       t->start, why);
}

static size_t tok_end(const struct geo_state *s, const struct geo_token *t)
{
    return (size_t)(t->start - s->text) + t->len;
}

/* Offset i is a place where Gmsh's lexer, starting afresh, reads the same tokens as this
 * check: not inside a string, a comment, a name or a number. */
static int geo_at_boundary(const struct geo_state *s, size_t i)
{
    return i >= s->len || !(s->inside[i / 8] & (1u << (i % 8)));
}

static int geo_line_of(const struct geo_state *s, size_t off)
{
    int line = 1;
    for (size_t i = 0; i < off && i < s->len; i++)
        line += s->text[i] == '\n';
    return line;
}

/* Takes n characters of look-ahead from the budget the raw scans share, so that a script of
 * unclosed `If (` or `Call` without ';' cannot make the check quadratic either. */
static int geo_charge(struct geo_state *s, size_t n)
{
    if (n > s->raw_budget) {
        s->raw_budget = 0;
        return -1;
    }
    s->raw_budget -= n;
    return 0;
}

/* Offset just after the bracket that closes the one at token `open`, or 0 when it never
 * closes (Gmsh reports the syntax error; nothing is skipped) or the budget ran out. */
static size_t geo_after_close(struct geo_state *s, const struct geo_token *open)
{
    char o = open->start[0], c = o == '(' ? ')' : '}';
    char scratch[8];
    struct geo_lexer lx = {s->text, open->start + 1, s->text + s->len, open->line, NULL, NULL,
                           scratch, sizeof scratch};
    int depth = 1;
    struct geo_token t;
    size_t after = 0;
    while (geo_next(&lx, &t) == 0 && t.kind != TOK_END) {
        if (tok_punct(&t, o)) {
            depth++;
        } else if (tok_punct(&t, c) && --depth == 0) {
            after = (size_t)(t.start - s->text) + 1;
            break;
        }
    }
    return geo_charge(s, (size_t)(lx.p - open->start)) == 0 ? after : 0;
}

/* Where Gmsh resumes after a raw scan must be a token boundary here. */
static int geo_check_resume(struct geo_state *s, const struct geo_token *t, size_t from,
                            const struct geo_skip *r, size_t resume, const char *what)
{
    if (r->exhausted)
        return refuse(s->err, s->errlen, t, "blocks nest too deeply for this check to follow "
                      "Gmsh's scans");
    if (resume == GEO_SKIP_EOF)
        return 0;
    if (resume - from > GEO_LONG_RUN && geo_runs_add(&s->runs, resume) != 0) {
        snprintf(s->err, s->errlen, "out of memory checking the .geo");
        return GEO_CHECK_REFUSED;
    }
    if (geo_at_boundary(s, resume))
        return 0;
    return geo_refuse_line(s->err, s->errlen, t->line, "%.*s: %s, and here it would stop at line "
                       "%d inside a string, comment or name and run the rest as code",
                       (int)t->len, t->start, what, geo_line_of(s, resume));
}

static int geo_check_skip_test(struct geo_state *s, const struct geo_token *t, size_t from)
{
    struct geo_skip r = {s->text, s->len, from, 0, &s->raw_budget, 0};
    size_t resume = geo_skip_test(&r);
    return geo_check_resume(s, t, from, &r, resume, "Gmsh skips a false branch by scanning "
                            "characters for EndIf, ElseIf or Else (strings not excepted)");
}

static int geo_check_skip(struct geo_state *s, const struct geo_token *t, size_t from,
                          const char *skip, const char *until, const char *what)
{
    struct geo_skip r = {s->text, s->len, from, 0, &s->raw_budget, 0};
    size_t resume = geo_skip_until(&r, skip, until);
    return geo_check_resume(s, t, from, &r, resume, what);
}

/* For, Macro and Call save the file position after the line Gmsh has read; EndFor, Call and
 * Return jump to a saved one after finishing the line they are on. Both ends of every jump
 * are the line end after `off`, so it must lie outside strings and comments; a line too long
 * for one read would put the position elsewhere. */
static int geo_check_jump(struct geo_state *s, const struct geo_token *t, size_t off)
{
    size_t start = off, end = off;
    if (s->line_valid && off >= s->line_start && off <= s->line_end) {
        start = s->line_start; /* the line of the previous jump: many on one line stay linear */
        end = s->line_end;
    } else {
        while (start > 0 && s->text[start - 1] != '\n' && s->text[start - 1] != '\r' &&
               off - start <= GEO_LINE_MAX)
            start--;
        while (end < s->len && s->text[end] != '\n' && s->text[end] != '\r' &&
               end - start <= GEO_LINE_MAX)
            end++;
        s->line_start = start;
        s->line_end = end;
        s->line_valid = 1;
    }
    if (end - start > GEO_LINE_MAX)
        return refuse(s->err, s->errlen, t, "on a line longer than 8000 characters: Gmsh "
                      "reads such a line in pieces and would jump into the middle of it");
    for (size_t i = 0; i < s->runs.n; i++)
        if (s->runs.end[i] >= start && s->runs.end[i] <= off)
            return refuse(s->err, s->errlen, t, "on the line where a comment or skipped block "
                          "of over 4096 characters ends: Gmsh may read that line in pieces "
                          "and would jump into the middle of it");
    if (end < s->len && !geo_at_boundary(s, end + 1))
        return refuse(s->err, s->errlen, t, "is followed by a string or comment that runs "
                      "past the end of its line: Gmsh loops and macros jump to line starts "
                      "and would read the rest as code");
    return 0;
}

/* After a look-ahead found nothing: refuses when that was for want of budget. */
static int geo_check_budget(struct geo_state *s, const struct geo_token *t)
{
    if (s->raw_budget > 0)
        return 0;
    return refuse(s->err, s->errlen, t, "blocks nest too deeply for this check to follow "
                  "Gmsh's scans");
}

/* The raw scans and jumps that start at token t (w[0]), if any. */
static int geo_check_control(struct geo_state *s)
{
    const struct geo_token *t = &s->w[0], *n1 = &s->w[1];
    if (t->kind != TOK_IDENT)
        return 0;
    if ((tok_is(t, "If") || tok_is(t, "ElseIf")) && tok_punct(n1, '(')) {
        size_t from = geo_after_close(s, n1);
        if (!from)
            return geo_check_budget(s, t);
        if (geo_check_skip_test(s, t, from) != 0)
            return GEO_CHECK_REFUSED;
        if (tok_is(t, "ElseIf"))
            return geo_check_skip(s, t, from, "If", "EndIf", "after a true branch Gmsh skips "
                                  "to EndIf by scanning characters");
        return 0;
    }
    if (tok_is(t, "Else"))
        return geo_check_skip(s, t, tok_end(s, t), "If", "EndIf", "after a true branch Gmsh "
                              "skips to EndIf by scanning characters");
    if (tok_is(t, "For")) {
        size_t from = 0;
        if (tok_punct(n1, '('))
            from = geo_after_close(s, n1);
        else if (n1->kind == TOK_IDENT && tok_is(&s->w[2], "In") && tok_punct(&s->w[3], '{'))
            from = geo_after_close(s, &s->w[3]);
        if (!from)
            return geo_check_budget(s, t);
        if (geo_check_jump(s, t, from) != 0)
            return GEO_CHECK_REFUSED;
        return geo_check_skip(s, t, from, "For", "EndFor", "Gmsh skips an empty loop by "
                              "scanning characters for EndFor");
    }
    if (tok_is(t, "Macro") || tok_is(t, "Function")) {
        /* `Macro name` or `Macro "name"`; a computed name ends where the grammar decides,
         * which this check does not follow. */
        if (n1->kind != TOK_IDENT && n1->kind != TOK_STRING)
            return refuse(s->err, s->errlen, t, "takes a plain name or string here (a "
                          "computed name is not followed by this check)");
        if (n1->kind == TOK_IDENT && (tok_punct(&s->w[2], '(') || tok_punct(&s->w[2], '[')))
            return refuse(s->err, s->errlen, t, "takes a plain name or string here (a "
                          "computed name is not followed by this check)");
        size_t from = tok_end(s, n1);
        if (geo_check_jump(s, t, from) != 0)
            return GEO_CHECK_REFUSED;
        return geo_check_skip(s, t, from, NULL, "Return", "Gmsh skips a macro body by "
                              "scanning characters for Return");
    }
    if (tok_is(t, "Call")) {
        /* The position saved is after the line holding the statement's ';'. */
        char scratch[8];
        struct geo_lexer lx = {s->text, t->start + t->len, s->text + s->len, t->line, NULL,
                               NULL, scratch, sizeof scratch};
        struct geo_token x;
        size_t semicolon = 0;
        while (geo_next(&lx, &x) == 0 && x.kind != TOK_END) {
            if (tok_punct(&x, ';')) {
                semicolon = (size_t)(x.start - s->text) + 1;
                break;
            }
        }
        if (geo_charge(s, (size_t)(lx.p - t->start)) != 0)
            return geo_check_budget(s, t);
        return semicolon ? geo_check_jump(s, t, semicolon) : 0;
    }
    if (tok_is(t, "Return") || tok_is(t, "EndFor"))
        return geo_check_jump(s, t, tok_end(s, t));
    return 0;
}

/* A command that reads another file (geo_file_words) at token w[0]: 0 when w[0] is none, 1
 * when it is one whose name is a literal naming a file of the bundle (recorded in s->reads),
 * GEO_CHECK_REFUSED otherwise. Gmsh takes the name relative to the folder of the script that
 * holds the command, where the worker puts every file of the bundle: a plain name the bundle
 * holds reads that file and nothing else. */
static int geo_check_file_word(struct geo_state *s)
{
    const struct geo_token *t = &s->w[0], *name;
    const struct geo_file_word *fw = NULL;
    char list[200] = "";
    size_t i, n, k = 0;
    int literal;

    for (i = 0; i < GEO_LEN(geo_file_words); i++)
        if (tok_is(t, geo_file_words[i].word))
            fw = &geo_file_words[i];
    if (!fw)
        return 0;
    if (!s->names)
        return refuse(s->err, s->errlen, t, "reads another file (a bundle may name its own "
                      "files)");
    if (!strcmp(fw->word, "ShapeFromFile")) {
        name = &s->w[2];
        literal = tok_punct(&s->w[1], '(') && name->kind == TOK_STRING &&
                  tok_punct(&s->w[3], ')');
    } else {
        name = &s->w[1];
        literal = name->kind == TOK_STRING && tok_punct(&s->w[2], ';');
    }
    if (!literal) {
        snprintf(s->err, s->errlen, "line %d: %s takes the literal name of a file of the "
                 "bundle here (a name computed by an expression is not followed by this "
                 "check)", t->line, fw->word);
        return GEO_CHECK_REFUSED;
    }
    n = name->len - 2; /* without its quotes */
    for (i = 0; i < s->nnames; i++) {
        if (strlen(s->names[i]) == n && !memcmp(s->names[i], name->start + 1, n)) {
            if (s->reads)
                s->reads[i] |= (unsigned char)fw->reads;
            return 1;
        }
        if (k < sizeof list)
            k += (size_t)snprintf(list + k, sizeof list - k, "%s%s", k ? ", " : "",
                                  s->names[i]);
    }
    snprintf(s->err, s->errlen, "line %d: %s \"%.*s\": not a file of the bundle, which holds "
             "%s (a bundle's files are named by their plain names: no folders)", t->line,
             fw->word, (int)(n > 128 ? 128 : n), name->start + 1, list);
    return GEO_CHECK_REFUSED;
}

/* First pass: the whole text through the lexer, filling the inside map; lexical refusals
 * (NUL bytes, long or open strings, open comments) come from here. */
static int geo_map(struct geo_state *s, uint8_t *inside)
{
    struct geo_lexer lx = {s->text, s->text, s->text + s->len, 1, inside, &s->runs, s->err,
                           s->errlen};
    struct geo_token t;
    do {
        if (geo_next(&lx, &t) != 0)
            return GEO_CHECK_REFUSED;
    } while (t.kind != TOK_END);
    return 0;
}

static int geo_check_tokens(struct geo_state *s)
{
    char *err = s->err;
    size_t errlen = s->errlen;
    for (int i = 0; i < GEO_WINDOW; i++) {
        if (geo_shift(s) != 0)
            return GEO_CHECK_REFUSED;
    }

    enum brace_kind stack[GEO_MAX_DEPTH];
    int depth = 0;        /* braces */
    int brackets = 0;     /* [ ] : ONELAB attribute lists live there */
    int parens = 0;
    int printf_parens = -1; /* paren depth outside the innermost open Printf( ... ) */
    int printf_closed = 0;  /* the previous token closed a Printf argument list */
    int boolean_pending = 0; /* a boolean operation's name is read, its first '{' is not */
    struct geo_token prev = {TOK_END, "", 0, 1};
    enum brace_kind last_closed = BRACE_OTHER;

    struct geo_token printf_tok = prev;

    while (s->w[0].kind != TOK_END) {
        const struct geo_token *t = &s->w[0], *n1 = &s->w[1], *n2 = &s->w[2];

        if (geo_check_control(s) != 0)
            return GEO_CHECK_REFUSED;

        if (printf_closed) {
            printf_closed = 0;
            if (t->kind == TOK_PUNCT && (tok_is(t, ">") || tok_is(t, ">>")))
                return refuse(err, errlen, &printf_tok, "output redirected with > or >> "
                              "writes a file");
        }

        int file_word = t->kind == TOK_IDENT ? geo_check_file_word(s) : 0;
        if (file_word < 0)
            return GEO_CHECK_REFUSED;
        if (file_word) {
            ; /* a file of the bundle, by a literal name: nothing else to check here */
        } else if (t->kind == TOK_IDENT) {
            for (size_t i = 0; i < GEO_LEN(geo_refused); i++)
                if (tok_is(t, geo_refused[i].word))
                    return refuse(err, errlen, t, geo_refused[i].why);

            if (tok_in(t, geo_booleans, GEO_LEN(geo_booleans)))
                boolean_pending = 1;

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
                if (tok_punct(&s->w[k], '[')) {
                    while (k < GEO_WINDOW - 1 && !tok_punct(&s->w[k], ']'))
                        k++;
                    k++;
                }
                int assigns = 0;
                const struct geo_token *name = NULL;
                while (k + 2 < GEO_WINDOW && tok_punct(&s->w[k], '.') &&
                       s->w[k + 1].kind == TOK_IDENT) {
                    if (!name)
                        name = &s->w[k + 1];
                    k += 2;
                }
                if (k + 1 < GEO_WINDOW && tok_is_assign(&s->w[k], &s->w[k + 1]))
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
                /* The first '{' after a boolean's name opens its objects, whatever came
                 * between: `BooleanDifference(3) = { ... }` as well as `BooleanUnion{ ... }`;
                 * the '{' right after the objects' '}' opens its tools. */
                enum brace_kind k = BRACE_OTHER;
                if (boolean_pending && parens == 0) {
                    k = BRACE_BOOL_OBJECT;
                    boolean_pending = 0;
                } else if (tok_punct(&prev, '}') && last_closed == BRACE_BOOL_OBJECT) {
                    k = BRACE_BOOL_TOOL;
                }
                if (depth >= GEO_MAX_DEPTH)
                    return geo_refuse_line(err, errlen, t->line, "braces nested deeper than %d",
                                       GEO_MAX_DEPTH);
                stack[depth++] = k;
                break;
            }
            case '}':
                last_closed = depth > 0 ? stack[--depth] : BRACE_OTHER;
                break;
            case ';':
                if (depth == 0)
                    boolean_pending = 0;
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
        prev = s->w[0];
        if (geo_shift(s) != 0)
            return GEO_CHECK_REFUSED;
    }
    return 0;
}

int geo_check(const char *text, size_t len, char *err, size_t errlen)
{
    return geo_check_bundle(text, len, NULL, 0, NULL, err, errlen);
}

int geo_check_bundle(const char *text, size_t len, const char *const *names, size_t nnames,
                     unsigned char *reads, char *err, size_t errlen)
{
    uint8_t *inside = calloc(len / 8 + 1, 1);
    if (!inside) {
        snprintf(err, errlen, "out of memory checking the .geo");
        return GEO_CHECK_REFUSED;
    }
    struct geo_state s;
    memset(&s, 0, sizeof s);
    s.text = text;
    s.len = len;
    s.inside = inside;
    s.err = err;
    s.errlen = errlen;
    s.names = names;
    s.nnames = nnames;
    s.reads = reads;
    /* Every block's scan reads at most the rest of the file; 64 passes over it cover ordinary
     * nesting and keep a file of a million nested Ifs from taking hours. The daemon checks on
     * its loop, so the passes are also bounded in all (GEO_RAW_MAX): a large script of
     * unclosed blocks costs it a fraction of a second, not seconds. */
    s.raw_budget = (len < GEO_RAW_MAX / 64 ? 64 * len : GEO_RAW_MAX) + 65536;
    s.lx = (struct geo_lexer){text, text, text + len, 1, NULL, NULL, err, errlen};
    int rc = geo_map(&s, inside);
    if (rc == 0)
        rc = geo_check_tokens(&s);
    free(s.runs.end);
    free(inside);
    return rc;
}

int geo_file_refs(const char *text, size_t len, geo_file_ref_cb *cb, void *data, char *err,
                  size_t errlen)
{
    struct geo_lexer lx = {text, text, text + len, 1, NULL, NULL, err, errlen};
    struct geo_token w[4];
    size_t i;

    for (i = 0; i < 4; i++)
        if (geo_next(&lx, &w[i]) != 0)
            return GEO_CHECK_REFUSED;
    while (w[0].kind != TOK_END) {
        for (i = 0; i < GEO_LEN(geo_file_words); i++) {
            const struct geo_token *name = NULL;
            if (w[0].kind != TOK_IDENT || !tok_is(&w[0], geo_file_words[i].word))
                continue;
            if (!strcmp(geo_file_words[i].word, "ShapeFromFile")) {
                if (tok_punct(&w[1], '(') && w[2].kind == TOK_STRING)
                    name = &w[2];
            } else if (w[1].kind == TOK_STRING) {
                name = &w[1];
            }
            if (name)
                cb(name->start + 1, name->len - 2, geo_file_words[i].reads, data);
        }
        memmove(&w[0], &w[1], 3 * sizeof w[0]);
        if (w[2].kind == TOK_END)
            w[3] = w[2];
        else if (geo_next(&lx, &w[3]) != 0)
            return GEO_CHECK_REFUSED;
    }
    return 0;
}
