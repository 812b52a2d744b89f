/* fuzz_geo.c: libFuzzer target over the .geo check the daemon runs on every submitted script
 * and bundle before any worker sees it (adapters/geo_check.h, geo_bundle.h). The check runs in
 * the daemon's own process, so a script that crashes it or makes it read out of bounds would
 * take every other client down with it.
 *
 * The first byte picks what the rest is: a script for geo_check, the same for geo_file_refs,
 * or a packed bundle for geo_bundle_unpack and geo_bundle_check. Besides crashes and sanitizer
 * reports it checks what callers rely on: a refusal always says something, an accepted script
 * is accepted the same way as a bundle of one file, and every name geo_file_refs reports lies
 * inside the text. tests/test_geo_check.c replays tests/fuzz/corpus_geo through
 * fuzz_geo_one(). */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "../../adapters/geo_bundle.h"
#include "../../adapters/geo_check.h"

struct refs_seen {
    const char *text;
    size_t len;
};

static void on_ref(const char *name, size_t len, int reads, void *data)
{
    const struct refs_seen *r = data;
    if (name < r->text || len > r->len || name + len > r->text + r->len)
        abort(); /* a name must be borrowed from the text */
    if (reads != GEO_READS_FILE && reads != GEO_READS_SCRIPT)
        abort();
}

static void check_script(const char *text, size_t len)
{
    char err[512] = "", err2[512] = "";
    int rc = geo_check(text, len, err, sizeof err);
    if (rc != 0 && (rc != GEO_CHECK_REFUSED || err[0] == '\0'))
        abort(); /* a refusal names what was wrong */
    if (rc == 0) {
        /* A script alone and the same script as a bundle with no other file: one verdict. */
        if (geo_check_bundle(text, len, NULL, 0, NULL, err2, sizeof err2) != 0)
            abort();
    }
}

static void check_refs(const char *text, size_t len)
{
    struct refs_seen r = {text, len};
    char err[512] = "";
    int rc = geo_file_refs(text, len, on_ref, &r, err, sizeof err);
    if (rc != 0 && (rc != GEO_CHECK_REFUSED || err[0] == '\0'))
        abort();
}

static void check_bundle(const unsigned char *blob, size_t len)
{
    struct geo_bundle_file files[GEO_BUNDLE_MAX_FILES + 1];
    char err[512] = "";
    long n = geo_bundle_unpack(blob, len, files, GEO_BUNDLE_MAX_FILES + 1);
    int rc;
    if (n < 0)
        return;
    for (long i = 0; i < n; i++)
        if (!files[i].name || files[i].data < blob || files[i].len > len ||
            files[i].data + files[i].len > blob + len)
            abort(); /* unpacked files point into the blob */
    rc = geo_bundle_check(files, (size_t)n, err, sizeof err);
    if (rc != 0 && (rc != GEO_CHECK_REFUSED || err[0] == '\0'))
        abort();
}

int fuzz_geo_one(const uint8_t *data, size_t size)
{
    char *copy;
    if (size < 1)
        return 0;
    /* An exact-size copy, so a read one byte past the end is a sanitizer report. */
    if (!(copy = malloc(size - 1 ? size - 1 : 1)))
        return 0;
    memcpy(copy, data + 1, size - 1);
    switch (data[0] % 3) {
    case 0:
        check_script(copy, size - 1);
        break;
    case 1:
        check_refs(copy, size - 1);
        break;
    default:
        check_bundle((const unsigned char *)copy, size - 1);
        break;
    }
    free(copy);
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    return fuzz_geo_one(data, size);
}
