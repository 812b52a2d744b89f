/* xmllint.h: test helper: `xmllint --noout` on a document held in memory (SVG, VTU), so the
 * suites check well-formedness with a real XML parser (scripts/deps installs libxml2-utils). */
#ifndef TESTS_SUPPORT_XMLLINT_H
#define TESTS_SUPPORT_XMLLINT_H

#include <criterion/criterion.h>
#include <criterion/logging.h>
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>

/* `what` names the document in the failure message ("SVG", "VTU"). */
static inline void expect_xmllint(const char *text, const char *what)
{
    char path[] = "/tmp/meshtune_xml_XXXXXX", cmd[128];
    int fd;
    FILE *f;
    /* A missing xmllint fails the test: passing a document nothing parsed would be a lie. */
    cr_assert_eq(system("command -v xmllint >/dev/null 2>&1"), 0,
                 "xmllint is not installed (scripts/deps installs libxml2-utils): the %s cannot "
                 "be checked by an XML parser", what);
    fd = mkstemp(path);
    cr_assert(fd >= 0);
    f = fdopen(fd, "w");
    cr_assert_not_null(f);
    fputs(text, f);
    fclose(f);
    snprintf(cmd, sizeof cmd, "xmllint --noout %s", path);
    cr_expect_eq(system(cmd), 0, "xmllint refused the %s (%s)", what, path);
    unlink(path);
}

#endif
