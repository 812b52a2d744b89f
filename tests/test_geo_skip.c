/* test_geo_skip.c: adapters/geo_skip.c against Gmsh 4.8's skip() and skipTest(), worked by
 * hand from Parser/Gmsh.l. Each case gives where Gmsh's lexer resumes: the offset of the
 * character after the '|' marker in `text` (the marker itself is removed before scanning). */
#include <criterion/criterion.h>
#include <string.h>

#include "../adapters/geo_skip.h"

enum scan { SCAN_TEST, SCAN_IF, SCAN_FOR, SCAN_MACRO };

struct skip_case {
    const char *name;
    enum scan scan;
    const char *text; /* '|' marks the resume point; none: the scan reaches the end */
};

static const struct skip_case skip_cases[] = {
    /* skipTest(): a false branch */
    {"endif", SCAN_TEST, " x = 1;\nEndIf| y = 2;\n"},
    {"endif inside a string (strings are not skipped)", SCAN_TEST, " x = \"EndIf|\";\n"},
    {"nested if", SCAN_TEST, " If (1) x = 1; EndIf\n y = 2;\nEndIf| z\n"},
    {"elseif: resume on it", SCAN_TEST, " x = 1;\n|ElseIf (1)\n"},
    {"else: resume after it", SCAN_TEST, " x = 1;\nElse| y\n"},
    {"endif in a line comment is skipped", SCAN_TEST, " // EndIf\nEndIf|\n"},
    {"endif in a block comment is skipped", SCAN_TEST, " /* EndIf */ EndIf|\n"},
    {"lost slash opens no comment", SCAN_TEST, " E/* EndIf| */\n"},
    {"lost quote", SCAN_TEST, " E\"EndIf|\"\n"},
    {"a digit before the keyword", SCAN_TEST, " x1EndIf|2\n"},
    {"letters after the keyword", SCAN_TEST, " EndIfX ElseIfY Elsewhere Iffy EndIf|\n"},
    {"a newline cuts the window", SCAN_TEST, " Else|\n"},
    {"no endif", SCAN_TEST, " x = 1;\n"},
    /* skip("If", "EndIf"): after a true branch; strings are skipped */
    {"endif in a string is skipped", SCAN_IF, " x = \"EndIf\";\nEndIf|\n"},
    {"lost quote after a true branch", SCAN_IF, " E\"EndIf|\"\n"},
    {"nested if after a true branch", SCAN_IF, " If (1) EndIf EndIf| \n"},
    /* skip("For", "EndFor") */
    {"empty loop", SCAN_FOR, "\n x = 1;\nEndFor|\n"},
    {"nested loop", SCAN_FOR, " For (1:2) EndFor EndFor| \n"},
    {"lost quote in a loop", SCAN_FOR, " F\"EndFor|\"\n"},
    /* skip(NULL, "Return") */
    {"macro body", SCAN_MACRO, "\n s = \"Return\";\nReturn|\n"},
    {"lost quote in a macro", SCAN_MACRO, " R\"Return|\";\n"},
    {"return in a comment", SCAN_MACRO, " // Return\n /* Return */ Return|\n"},
};

static size_t run_scan(enum scan scan, const char *text, size_t len, size_t *budget,
                       int *exhausted)
{
    struct geo_skip r = {text, len, 0, 0, budget, 0};
    size_t at = 0;
    switch (scan) {
    case SCAN_TEST:
        at = geo_skip_test(&r);
        break;
    case SCAN_IF:
        at = geo_skip_until(&r, "If", "EndIf");
        break;
    case SCAN_FOR:
        at = geo_skip_until(&r, "For", "EndFor");
        break;
    case SCAN_MACRO:
        at = geo_skip_until(&r, NULL, "Return");
        break;
    }
    *exhausted = r.exhausted;
    return at;
}

Test(geo_skip, table)
{
    for (size_t i = 0; i < sizeof skip_cases / sizeof skip_cases[0]; i++) {
        const struct skip_case *c = &skip_cases[i];
        char text[256];
        const char *bar = strchr(c->text, '|');
        size_t want = GEO_SKIP_EOF, n = 0;
        for (const char *p = c->text; *p; p++)
            if (*p != '|')
                text[n++] = *p;
        if (bar)
            want = (size_t)(bar - c->text);
        size_t budget = 1 << 20;
        int exhausted;
        size_t got = run_scan(c->scan, text, n, &budget, &exhausted);
        cr_expect_eq(got, want, "%s: resumes at %zd, expected %zd", c->name, (ssize_t)got,
                     (ssize_t)want);
        cr_expect_not(exhausted, "%s", c->name);
    }
}

Test(geo_skip, budget_runs_out)
{
    const char text[] = " x = 1; y = 2; z = 3;\nEndIf\n";
    size_t budget = 5;
    int exhausted;
    cr_expect_eq(run_scan(SCAN_TEST, text, sizeof text - 1, &budget, &exhausted), GEO_SKIP_EOF);
    cr_expect(exhausted);
}
