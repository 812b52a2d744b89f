/* corpus.h: replays a libFuzzer corpus folder through a fuzz target's body in a criterion
 * suite, so a crash the fuzzer once found stays fixed in builds without clang. */
#ifndef TESTS_SUPPORT_CORPUS_H
#define TESTS_SUPPORT_CORPUS_H

#include <criterion/criterion.h>
#include <dirent.h>
#include <stdint.h>
#include <stdio.h>

/* Calls one() on the bytes of every file of dir (relative to the repository root, where the
 * suites run) but dot files; returns how many. Inputs are read up to 64 KiB. */
static inline int corpus_replay(const char *dir, int (*one)(const uint8_t *, size_t))
{
    static unsigned char buf[65536];
    DIR *d = opendir(dir);
    struct dirent *de;
    int n = 0;
    cr_assert_not_null(d, "%s: run from the repository root", dir);
    while ((de = readdir(d))) {
        char path[512];
        FILE *f;
        size_t len;
        if (de->d_name[0] == '.')
            continue;
        snprintf(path, sizeof path, "%s/%s", dir, de->d_name);
        cr_assert_not_null(f = fopen(path, "rb"), "%s", path);
        len = fread(buf, 1, sizeof buf, f);
        fclose(f);
        one(buf, len);
        n++;
    }
    closedir(d);
    return n;
}

#endif
