/* test_geo_check.c: adapters/geo_check.c on scripts that must pass and scripts that must not. */
#include <criterion/criterion.h>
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

/* A NUL byte or non-ASCII byte is just a punctuation token; the scan must not stop early. */
Test(geo_check, binary_bytes_do_not_hide_commands)
{
    const char text[] = "x = 1;\0\xff\xfe SystemCall \"y\";";
    char err[512];
    cr_expect_eq(geo_check(text, sizeof text - 1, err, sizeof err), GEO_CHECK_REFUSED);
}
