/* test_geo_check.c: adapters/geo_check.c on scripts that must pass and scripts that must not. */
#include <criterion/criterion.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../adapters/geo_check.h"

struct geo_case {
    const char *name;
    const char *text;
    const char *refusal; /* NULL: must pass; else a substring of the message */
};

static const struct geo_case geo_cases[] = {
    /* ordinary modelling */
    {"square", "Point(1) = {0,0,0,0.1};\nPoint(2) = {1,0,0,0.1};\nLine(1) = {1,2};\n", NULL},
    {"options", "Mesh.Algorithm = 6; Geometry.Tolerance = 1e-8; Mesh.MeshSizeMax = .5;\n", NULL},
    {"occ", "SetFactory(\"OpenCASCADE\");\nRectangle(1) = {0,0,0,1,1};\n", NULL},
    {"boolean delete",
     "SetFactory(\"OpenCASCADE\");\nRectangle(1) = {0,0,0,2,2};\nDisk(2) = {1,1,0,0.5};\n"
     "BooleanDifference{ Surface{1}; Delete; }{ Surface{2}; Delete; }\n", NULL},
    {"boolean delete assigned",
     "s() = BooleanFragments{ Surface{1}; Delete; }{ Curve{3}; Delete; };\n", NULL},
    {"entity delete", "Delete { Point{5}; }\nRecursive Delete { Surface{2}; }\n", NULL},
    {"keyword in comment", "// SystemCall \"touch x\";\n/* Include \"a.geo\"; Save \"b\"; */\n"
     "Point(1) = {0,0,0};\n", NULL},
    {"keyword in string", "Printf(\"we do not SystemCall or Include here\");\n", NULL},
    {"printf to log", "Printf(\"area %g\", 2) ;\nIf (a > 2) b = 1; EndIf\n", NULL},
    {"general terminal", "General.Terminal = 1;\nGeneral.ExpertMode = 1;\n", NULL},
    {"general read", "x = General.NumThreads;\n", NULL},
    {"physical names", "Physical Surface(\"plate\", 7) = {1};\nPhysical Curve(\"edge\") = {2};\n",
     NULL},
    {"onelab define", "DefineConstant[ r = {0.2, Name \"Parameters/radius\"} ];\n", NULL},
    {"identifier prefix", "SystemCallCount = 3; Included = 1; MergeLevel = 2;\n", NULL},
    {"background mesh", "Background Mesh View[0];\n", NULL},
    {"macro", "Macro Hole\n  Circle(10) = {1,2,3};\nReturn\nCall Hole;\n", NULL},
    {"boolean delete with tag (tutorial t16)",
     "Box(1) = {0,0,0, 1,1,1};\nBox(2) = {0,0,0, 0.5,0.5,0.5};\n"
     "BooleanDifference(3) = { Volume{1}; Delete; }{ Volume{2}; Delete; };\n", NULL},
    {"boolean delete with tag and call",
     "BooleanUnion(100) = { Volume{1}; Delete; }{ Volume{reg()}; Delete; };\n", NULL},
    {"if branches", "If (a == 1)\n  x = \"one\";\nElseIf (a == 2)\n  x = 'two';\nElse\n"
     "  x = \"many\";\nEndIf\n", NULL},
    {"nested ifs", "If (0)\n  If (1) x = 1; Else y = 2; EndIf\nElseIf (1)\n  z = 3;\nEndIf\n",
     NULL},
    {"endif in a comment of a false branch", "If (0)\n  x = 1; // EndIf\n  y = 2;\n"
     "  /* EndIf */ z = 3;\nEndIf\n", NULL},
    {"endif-like names", "If (0)\n  EndIfX = 1; ElseIfY = 2; Elsewhere = 3;\nEndIf\n", NULL},
    {"return in a string of a macro", "Macro m\n  s = \"Return\";\nReturn\nCall m;\n", NULL},
    {"loops", "For i In {1:3}\n  Point(i) = {i, 0, 0};\nEndFor\nFor (1:0)\n  x = 'EndFor';\n"
     "EndFor\n", NULL},
    {"multi-line comment before a loop", "/* a\n b */ For (1:2)\n  x = 1; /* c\n d */\n"
     "EndFor\n", NULL},
    {"homology", "Homology {{1}, {}};\nCohomology(1) {{1}, {}};\n", NULL},

    /* effects outside the model */
    {"systemcall", "Point(1) = {0,0,0};\nSystemCall \"touch /tmp/x\";\n", "line 2: SystemCall"},
    {"system", "System \"rm -rf /\";", "line 1: System runs a shell command"},
    {"nonblocking", "NonBlockingSystemCall \"x\";", "NonBlockingSystemCall"},
    {"systemcall strcat", "SystemCall StrCat(\"to\", \"uch x\");", "SystemCall"},
    {"include", "Include \"other.geo\";", "Include reads another file"},
    {"merge", "Merge \"a.step\";", "Merge"},
    {"shapefromfile", "v() = ShapeFromFile(\"a.brep\");", "ShapeFromFile"},
    {"save", "Mesh.Algorithm = 5;\n\n\nSave \"out.msh\";", "line 4: Save writes a file"},
    {"print", "Print \"shot.png\";", "Print"},
    {"onelabrun", "OnelabRun(\"x\", \"/bin/sh\");", "OnelabRun"},
    {"sendtoserver", "View[0].SendToServer \"x\";", "SendToServer"},
    {"createdir", "CreateDir \"d\";", "CreateDir"},
    {"exit", "Exit;", "Exit stops"},
    {"sleep", "Sleep 100;", "Sleep"},
    {"printf to file", "Printf(\"x\") > \"leak.txt\";", "line 1: Printf output redirected"},
    {"printf append", "Printf(\"%g\", Sin(1)) >> \"f.txt\";", "Printf output redirected"},
    {"printf append strcat", "Printf(\"%g\", 1) >> StrCat(\"f\", \".txt\");", "Printf"},
    {"delete model", "Delete Model;", "Delete outside"},
    {"delete options", "Delete Options;", "Delete outside"},
    {"top-level bare delete", "Delete;", "Delete outside"},
    {"delete in plain braces", "If (1) { Delete; } EndIf", "Delete outside"},
    {"general filename", "General.FileName = \"x\";", "General options can name"},
    {"general nested", "General.Color.Background = Red;", "General options"},
    {"solver executable", "Solver.Executable0 = \"/bin/sh\";", "Solver options"},
    {"general plus", "General.NumThreads += 1;", "General options"},
    {"mesh command", "Mesh 2;", "Mesh as a command"},
    {"unknown string command", "DeleteLater \"x\";", "DeleteLater is an unknown command"},
    {"getenv", "h = GetEnv(\"HOME\");", "GetEnv"},
    {"plugin", "Plugin(Skin).Run;", "Plugin"},
    {"s2n", "S2N[\"x\"] = 1;", "S2N"},
    {"unterminated string", "Point(1) = {0,0,0};\nx = \"abc;\n", "line 2: string never ends"},
    {"unterminated comment", "/* abc", "comment never ends"},
    {"split by comment", "System/* */Call \"x\";", "System runs"},
    {"single quotes", "SystemCall 'touch x';", "SystemCall"},
    {"setnumber", "SetNumber(\"Solver/x\", 1);", "SetNumber writes ONELAB"},
    {"printf to a built name", "Printf(\"x\") > Sprintf(\"f%g\", 1);", "Printf output"},
    {"external process field",
     "Field[1] = ExternalProcess;\nField[1].CommandLine = \"sh -c 'touch p'\";\n",
     "line 1: ExternalProcess as a size field runs a program"},
    {"structured field", "Field[2] = Structured;\nField[2].FileName = \"/etc/passwd\";\n",
     "line 1: Structured as a size field reads another file"},

    /* Gmsh's raw scans. Every case with a SystemCall ran it in Gmsh 4.8.4 (checked with a
     * Printf in its place); the others are refused as unfollowable, not as exploits. */
    {"endif in a string of a false branch",
     "If (0)\n  x = \"EndIf SystemCall 'touch p'; //\";\nEndIf\n",
     "line 1: If: Gmsh skips a false branch by scanning characters for EndIf"},
    {"endif in a comment after a lost character",
     "If (0)\n  x = 1; E/* EndIf; SystemCall 'touch p'; */\nEndIf\n",
     "would stop at line 2 inside a string, comment or name"},
    {"endif after a digit inside a name (Gmsh resumes inside it)",
     "If (0)\n  x1EndIf2 = 1;\nEndIf\n",
     "line 1: If: Gmsh skips"},
    {"endif in a string of a false elseif",
     "If (0)\n  x = 1;\nElseIf (0)\n  y = \"EndIf SystemCall 'touch p'; //\";\nEndIf\n",
     "line 3: ElseIf: Gmsh skips a false branch"},
    {"else in a string of a false branch",
     "If (0)\n  y = \"Else SystemCall 'touch p'; //\";\nEndIf\n", "line 1: If: Gmsh skips"},
    {"endif in a string after a nested if",
     "If (0)\n  If (1) EndIf\n  x = \"EndIf SystemCall 'touch p'; //\";\nEndIf\n",
     "line 1: If: Gmsh skips"},
    {"endif behind a lost quote after a true branch",
     "If (1)\n  x = 1;\nElse\n  x = E\"EndIf; SystemCall 'touch p'; //\";\nEndIf\n",
     "line 3: Else: after a true branch Gmsh skips to EndIf"},
    {"endif behind a lost quote after a true elseif",
     "If (0)\nElseIf (1)\n  x = 1;\nElseIf (1)\n  x = E\"EndIf; SystemCall 'p'; //\";\n"
     "EndIf\n", "ElseIf: after a true branch Gmsh skips to EndIf"},
    {"return behind a lost quote in a macro",
     "Macro m\n  x = R\"Return; SystemCall 'touch p'; //\";\nReturn\n",
     "line 1: Macro: Gmsh skips a macro body by scanning characters for Return"},
    {"return in a comment of a macro after a lost character",
     "Function f\n  R/* Return; SystemCall 'touch p'; */\nReturn\n", "line 1: Function: Gmsh"},
    {"endfor behind a lost quote in an empty loop",
     "For (1:0)\n  x = F\"EndFor; SystemCall 'touch p'; //\";\nEndFor\n",
     "line 1: For: Gmsh skips an empty loop"},
    {"macro with a computed name", "Macro StrCat(\"a\", \"b\")\nReturn\n",
     "line 1: Macro takes a plain name or string"},

    /* Gmsh's jumps: loops and macros restart at the line after their header, after the rest
     * of the line that jumps (the string there runs on into the jump's target) */
    {"string past the line of a loop header",
     "For i In {1:2} x = \"\nSystemCall 'touch p'; //\";\nEndFor\n",
     "line 1: For is followed by a string or comment that runs past the end of its line"},
    {"string past the line of a macro header",
     "Macro m x = \"\nSystemCall 'touch p'; //\";\nReturn\nCall m;\n", "line 1: Macro is "
     "followed by a string"},
    {"string past the line of a call",
     "Macro m\nx = 1;\nReturn\nCall m; x = \"\n; SystemCall 'touch p'; //\";\n",
     "line 4: Call is followed by a string"},
    {"string past the line of a return",
     "Macro m\nx = 1;\nReturn x = \"\n\";\nCall m;\ny = \"; SystemCall 'touch p'; //\";\n",
     "line 3: Return is followed"},
    {"string past the line of an endfor",
     "For (1:2)\nx = 1;\nEndFor x = \"\n; SystemCall 'touch p'; //\";\n", "line 3: EndFor is"},
    {"carriage return inside a comment of a loop header",
     "For (1:2) // c\rSystemCall 'touch p';\nEndFor\n", "line 1: For is followed"},

};

Test(geo_check, table)
{
    for (size_t i = 0; i < sizeof geo_cases / sizeof geo_cases[0]; i++) {
        const struct geo_case *c = &geo_cases[i];
        char err[512] = "";
        int rc = geo_check(c->text, strlen(c->text), err, sizeof err);
        if (!c->refusal) {
            cr_expect_eq(rc, 0, "%s: refused: %s", c->name, err);
        } else {
            cr_expect_eq(rc, GEO_CHECK_REFUSED, "%s: accepted", c->name);
            cr_expect(strstr(err, c->refusal) != NULL, "%s: message '%s' lacks '%s'", c->name,
                      err, c->refusal);
        }
    }
}

Test(geo_check, every_message_points_to_data_formats)
{
    char err[512];
    cr_assert_eq(geo_check("Include \"x\";", 12, err, sizeof err), GEO_CHECK_REFUSED);
    cr_expect(strstr(err, "STEP") != NULL, "%s", err);
}

/* Gmsh's lexer takes a NUL byte for the end of the file inside a string or a comment and
 * reads what follows as code; a non-ASCII byte is just a punctuation token. */
static void expect_refused(const char *text, size_t len, const char *what)
{
    char err[512] = "";
    cr_expect_eq(geo_check(text, len, err, sizeof err), GEO_CHECK_REFUSED, "accepted: %s", what);
    cr_expect(strstr(err, what) != NULL, "message '%s' lacks '%s'", err, what);
}

Test(geo_check, nul_bytes_are_refused)
{
    const char in_string[] = "x = \"a\0; SystemCall 'touch p'; //\";\n";
    const char in_comment[] = "// a\0 SystemCall 'touch p';\n";
    const char in_block[] = "/* a\0 */ SystemCall 'touch p'; /* */\n";
    const char in_code[] = "x = 1;\0\xff\xfe y = 2;";
    expect_refused(in_string, sizeof in_string - 1, "line 1: NUL byte: Gmsh ends the string");
    expect_refused(in_comment, sizeof in_comment - 1, "line 1: NUL byte: Gmsh ends the comment");
    expect_refused(in_block, sizeof in_block - 1, "NUL byte: Gmsh ends the comment");
    expect_refused(in_code, sizeof in_code - 1, "line 1: NUL byte");
}

Test(geo_check, high_bytes_do_not_hide_commands)
{
    const char text[] = "x = 1;\xff\xfe SystemCall \"y\";";
    expect_refused(text, sizeof text - 1, "SystemCall");
}

/* Gmsh copies a string into char[1024]: 1023 characters pass, one more ends the string there
 * and Gmsh lexes the rest as code (`"aaaa…a; SystemCall 'x'; //"`). */
Test(geo_check, string_length_limit)
{
    static char text[2048];
    char err[512] = "";
    for (size_t n = 1023; n <= 1024; n++) {
        memset(text, 0, sizeof text);
        strcpy(text, "x = \"");
        memset(text + 5, 'a', n - 20);
        strcat(text, "; SystemCall 'p'; //\";\n");
        size_t content = strlen(text) - 5 - 3;
        cr_assert_eq(content, n);
        int rc = geo_check(text, strlen(text), err, sizeof err);
        if (n == 1023) {
            cr_expect_eq(rc, 0, "1023 characters refused: %s", err);
        } else {
            cr_expect_eq(rc, GEO_CHECK_REFUSED, "1024 characters accepted");
            cr_expect(strstr(err, "line 1: string longer than 1023 characters: Gmsh would run "
                                  "the rest as code") != NULL, "%s", err);
        }
    }
}

/* A script of many nested false Ifs makes every If scan to the end of the file: the check
 * bounds that work and says so rather than taking quadratic time. */
Test(geo_check, deep_nesting_is_bounded)
{
    size_t n = 20000, len = n * 7;
    char *text = malloc(len + 1);
    cr_assert(text);
    for (size_t i = 0; i < n; i++)
        memcpy(text + 7 * i, "If (0)\n", 7);
    text[len] = 0;
    expect_refused(text, len, "blocks nest too deeply");
    free(text);
}

/* That work is bounded in all, not only per byte: in 8 MiB of false Ifs each scans about 8
 * MiB, and the 64 MiB the scans may read together run out within the first ten (64 passes
 * over the file, 512 MiB, took the daemon's loop seconds). */
Test(geo_check, raw_scans_are_bounded_in_all)
{
    size_t n = (8u << 20) / 7, len = n * 7;
    char *text = malloc(len + 1), err[512] = "";
    cr_assert(text);
    for (size_t i = 0; i < n; i++)
        memcpy(text + 7 * i, "If (0)\n", 7);
    text[len] = 0;
    cr_assert_eq(geo_check(text, len, err, sizeof err), GEO_CHECK_REFUSED);
    int line = 0;
    cr_assert_eq(sscanf(err, "line %d:", &line), 1, "%s", err);
    cr_expect(line <= 10 && strstr(err, "blocks nest too deeply"), "%s", err);
    free(text);
}

/* The look-aheads for a condition's ')' and a Call's ';' share that bound. */
Test(geo_check, unclosed_lookaheads_are_bounded)
{
    static const char *const units[] = {"If (\n", "Call \n"};
    for (int k = 0; k < 2; k++) {
        size_t n = 50000, u = strlen(units[k]), len = n * u;
        char *text = malloc(len + 1);
        cr_assert(text);
        for (size_t i = 0; i < n; i++)
            memcpy(text + u * i, units[k], u);
        text[len] = 0;
        expect_refused(text, len, "blocks nest too deeply");
        free(text);
    }
}

/* Gmsh's lexer reads a line at a time, but a shorter piece when it holds a long run of text
 * it consumed itself; For then saves a position in the middle of the line, inside the string
 * here, and EndFor jumps there. Both shapes ran the Printf in Gmsh 4.8.4 (16000 characters). */
Test(geo_check, long_run_before_a_loop_header)
{
    static const char *const opens[] = {"/*", "If (0)"};
    static const char *const closes[] = {"*/", "EndIf"};
    for (int k = 0; k < 2; k++) {
        size_t cap = 20000, n = 0;
        char *text = malloc(cap);
        cr_assert(text);
        n += (size_t)sprintf(text + n, "%s\n", opens[k]);
        for (int i = 0; i < 160; i++) {
            memset(text + n, 'a', 99);
            n += 99;
            text[n++] = '\n';
        }
        n += (size_t)sprintf(text + n, "%s For (1:2) x = \"", closes[k]);
        for (int i = 0; i < 30; i++)
            n += (size_t)sprintf(text + n, " ; SystemCall 'p'; ");
        n += (size_t)sprintf(text + n, "\";\ny = 1;\nEndFor\n");
        cr_assert_lt(n, cap);
        expect_refused(text, n, "line 162: For on the line where a comment or skipped block of "
                                "over 4096 characters ends");
        free(text);
    }
}

/* ---- the fuzzer's corpus: every input must go through without a crash or a leak ---- */

/* The fuzz target's body, compiled here without libFuzzer: its LLVMFuzzerTestOneInput is
 * just an unused function in this binary. */
#include "fuzz/fuzz_geo.c"
#include "support/corpus.h"

Test(geo_check, fuzz_corpus_replays)
{
    cr_expect_gt(corpus_replay("tests/fuzz/corpus_geo", fuzz_geo_one), 40);
}

/* The hostile shapes of the corpus are refused by the check itself, not only survived. */
Test(geo_check, fuzz_corpus_hostile_shapes_are_refused)
{
    static const char *const refused[] = {"script-if-false-endif-in-string", "script-long-string",
                                          "script-macro-call", "script-for-empty",
                                          "script-comments-nested", "script-systemcall"};
    for (size_t i = 0; i < sizeof refused / sizeof *refused; i++) {
        char path[256], err[512] = "";
        static char buf[65536];
        FILE *f;
        size_t len;
        snprintf(path, sizeof path, "tests/fuzz/corpus_geo/%s", refused[i]);
        cr_assert_not_null(f = fopen(path, "rb"), "%s", path);
        len = fread(buf, 1, sizeof buf, f);
        fclose(f);
        cr_assert_gt(len, 1);
        cr_expect_eq(geo_check(buf + 1, len - 1, err, sizeof err), GEO_CHECK_REFUSED, "%s",
                     refused[i]);
        cr_expect_neq(err[0], '\0', "%s", refused[i]);
    }
}
