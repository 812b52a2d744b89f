/* worker_geometry.c: the worker's loaded geometries — an LRU cache of geometries, each with
 * its own folder and process (worker_zygote.c), and geometry shipped over the pipe. Meshing and
 * scoring are worker_eval.c's.
 */
#define _GNU_SOURCE
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "../util/base64.h"
#include "../util/dir.h"
#include "../util/sha256.h"
#include "../util/io.h"
#include "adapter.h"
#include "geo_bundle.h"
#include "worker_int.h"

static void geometry_free(struct worker_geometry *g)
{
    zygote_stop(g);
    if (g->dir) /* its copy, meshes not yet moved, whatever the mesher left */
        dir_remove_tree(g->dir);
    free(g->dir);
    free(g->copy);
    free(g->path);
    free(g->inspection);
    memset(g, 0, sizeof *g);
}

void geometry_drop(struct worker *w, size_t i)
{
    geometry_free(&w->cache[i]);
    w->cache[i] = w->cache[--w->ncache];
}

/* Lowercase extension including the dot, "" if none (borrowed into buf). */
static const char *file_ext(const char *path, char *buf, size_t len)
{
    const char *slash = strrchr(path, '/'), *dot = strrchr(path, '.');
    if (!dot || (slash && dot < slash) || strlen(dot) >= len) {
        buf[0] = '\0';
        return buf;
    }
    size_t i = 0;
    for (; dot[i]; i++)
        buf[i] = (char)(dot[i] >= 'A' && dot[i] <= 'Z' ? dot[i] + 32 : dot[i]);
    buf[i] = '\0';
    return buf;
}

/* Replaces every occurrence of `from` in `msg` by `to`: the mesher's messages name the private
 * copy, the user must read the file they submitted. */
static void message_rename(char *msg, size_t len, const char *from, const char *to)
{
    char out[2048];
    size_t n = 0, fl = strlen(from), tl = strlen(to);
    for (const char *p = msg; *p && n + 1 < sizeof out;) {
        if (fl && !strncmp(p, from, fl) && n + tl + 1 < sizeof out) {
            memcpy(out + n, to, tl);
            n += tl;
            p += fl;
        } else {
            out[n++] = *p++;
        }
    }
    out[n] = '\0';
    worker_copy_str(msg, len, out);
}

/* Finds or loads the geometry (path, sha256). The file is read once, its hash checked against
 * the request, and the verified bytes copied into a folder of the geometry's own, where its
 * geometry process loads them (see "evaluation processes"): what is loaded is what was hashed,
 * whatever happens to the original meanwhile. A bundle (a .bundle path, geo_bundle.h) is
 * unpacked there: its main file is the copy loaded and the others lie beside it under their
 * own names, where Gmsh's Merge, Include and ShapeFromFile find them, inside the folder the
 * sandbox lets the geometry process read. A cache hit trusts the (path, sha256) pair without
 * reading the file again. On failure *cause says whose fault it is. */
/* Is `ext` (".geo", lowercase) one of the adapter's formats? Else a message naming them. */
static int format_known(const char *path, const char *ext, char *err, size_t errlen)
{
    const char *const *f = adapter_ops.formats();
    char list[256] = "";
    size_t n = 0;
    for (; f && *f; f++) {
        if (ext[0] == '.' && !strcmp(ext + 1, *f))
            return 0;
        n += (size_t)snprintf(list + n, n < sizeof list ? sizeof list - n : 0, "%s.%s",
                              n ? ", " : "", *f);
        if (n >= sizeof list)
            n = sizeof list - 1;
    }
    snprintf(err, errlen, "%s: unsupported geometry format: the %s adapter reads only %s", path,
             adapter_ops.name, list[0] ? list : "(nothing)");
    return -1;
}

int geometry_get(struct worker *w, const char *path, const char *sha, uint64_t memory_limit,
                 struct worker_geometry **out, char *err, size_t errlen,
                 const char **cause)
{
    *cause = CAUSE_GEOMETRY;
    for (size_t i = 0; i < w->ncache; i++) {
        struct worker_geometry *g = &w->cache[i];
        if (!strcmp(g->path, path) && (!sha || !strcmp(g->sha256, sha))) {
            g->last_used = ++w->clock;
            *out = g;
            return 0;
        }
    }
    char ext[16], dir[PATH_MAX], copy[PATH_MAX + GEO_BUNDLE_NAME_MAX + 32];
    struct geo_bundle_file files[GEO_BUNDLE_MAX_FILES + 1];
    long nfiles = 0;
    file_ext(path, ext, sizeof ext);
    if (strcmp(ext, "." GEO_BUNDLE_FORMAT) != 0 && format_known(path, ext, err, errlen) != 0)
        return -1;
    char *buf = NULL;
    size_t len = 0;
    if (worker_read_file(path, &buf, &len, err, errlen))
        return -1;
    char hex[65];
    sha256_hex(buf, len, hex);
    if (sha && strcmp(hex, sha) != 0) {
        snprintf(err, errlen, "%s: sha256 is %s, the request says %s", path, hex, sha);
        free(buf);
        return -1;
    }
    if (!strcmp(ext, "." GEO_BUNDLE_FORMAT)) {
        /* A bundle (geo_bundle.h): its main file is loaded, the others lie beside it. */
        nfiles = geo_bundle_unpack((const unsigned char *)buf, len, files,
                                   GEO_BUNDLE_MAX_FILES + 1);
        if (nfiles < 1) {
            snprintf(err, errlen, "%s: not a geometry bundle", path);
            free(buf);
            return -1;
        }
        for (long i = 0; i < nfiles; i++)
            if (geo_bundle_name_refusal(files[i].name)) {
                snprintf(err, errlen, "%s: a file of the bundle is named '%.128s', which %s",
                         path, files[i].name, geo_bundle_name_refusal(files[i].name));
                free(buf);
                return -1;
            }
        file_ext(files[0].name, ext, sizeof ext);
        if (format_known(files[0].name, ext, err, errlen) != 0) {
            free(buf);
            return -1;
        }
    }
    if (w->ncache >= w->cache_max) {
        size_t oldest = 0;
        for (size_t i = 1; i < w->ncache; i++)
            if (w->cache[i].last_used < w->cache[oldest].last_used)
                oldest = i;
        geometry_drop(w, oldest);
    }
    struct worker_geometry *g = &w->cache[w->ncache];
    memset(g, 0, sizeof *g);
    /* A fixed-length name: the geometry process gets it on its command line and Gmsh keeps
     * the file name, so a longer name would shift every later allocation (determinism). */
    if (snprintf(dir, sizeof dir, "%.3900s/g%06u", w->scratch, ++w->copies) >= (int)sizeof dir) {
        snprintf(err, errlen, "the worker's scratch folder's name is too long");
        *cause = CAUSE_ENVIRONMENT;
        free(buf);
        return -1;
    }
    if (nfiles)
        snprintf(copy, sizeof copy, "%s/%s", dir, files[0].name);
    else
        snprintf(copy, sizeof copy, "%s/geometry%s", dir, ext);
    if (mkdir(dir, 0700) != 0) {
        snprintf(err, errlen, "cannot create a folder for %s in the worker's scratch folder: %s",
                 path, strerror(errno));
        *cause = CAUSE_ENVIRONMENT;
        free(buf);
        return -1;
    }
    g->dir = strdup(dir);
    int wrc = 0;
    if (!nfiles)
        wrc = io_write_file(copy, buf, len, O_EXCL, 0600);
    for (long i = 0; i < nfiles && wrc == 0; i++) {
        char member[PATH_MAX + GEO_BUNDLE_NAME_MAX + 32];
        snprintf(member, sizeof member, "%s/%s", dir, files[i].name);
        wrc = io_write_file(member, files[i].data, files[i].len, O_EXCL, 0600);
    }
    free(buf);
    if (wrc != 0) {
        snprintf(err, errlen, "cannot copy %s into the worker's scratch folder: %s", path,
                 strerror(-wrc));
        *cause = CAUSE_ENVIRONMENT;
        geometry_free(g);
        return -1;
    }
    g->path = strdup(path);
    g->copy = strdup(copy);
    if (!g->path || !g->copy || !g->dir) {
        geometry_free(g);
        snprintf(err, errlen, "worker out of memory");
        *cause = CAUSE_ENVIRONMENT;
        return -1;
    }
    memcpy(g->sha256, hex, sizeof hex);
    g->last_used = ++w->clock;
    char lerr[1536] = "";
    if (zygote_start(w, g, memory_limit, lerr, sizeof lerr, cause) != 0) {
        message_rename(lerr, sizeof lerr, g->copy, path);
        if (nfiles) { /* the other files of a bundle by their own names */
            char prefix[PATH_MAX + 2];
            snprintf(prefix, sizeof prefix, "%s/", g->dir);
            message_rename(lerr, sizeof lerr, prefix, "");
        }
        message_rename(lerr, sizeof lerr, g->dir, "(scratch)");
        /* Messages of the mesher may not name the file; say which file the request meant. */
        if (strstr(lerr, path))
            worker_copy_str(err, errlen, lerr);
        else
            snprintf(err, errlen, "%.300s: %.1200s", path, lerr[0] ? lerr : "cannot be loaded");
        geometry_free(g);
        return -1;
    }
    w->ncache++;
    *out = g;
    return 0;
}

/* ---- geometry shipped over the pipe (adapters/PROTOCOL.md, "Geometry without a shared file
 * system") ----
 *
 * A remote worker (a Slurm step, an ssh host) cannot open the daemon's path, so the daemon sends
 * the bytes once per worker process in geometry.content_base64. The worker verifies them
 * against geometry.sha256 and keeps them as scratch/shipped-<sha256><ext> for the rest of its
 * life, never evicted (the loaded-geometry LRU above is separate: an evicted geometry is loaded
 * again from this copy). Any later request naming that sha256 uses the copy, whatever its path
 * says, so the daemon sends the content only the first time. */

/* scratch/shipped-<sha256><ext>; -1 if it does not fit (a scratch folder near PATH_MAX). */
int shipped_path(const struct worker *w, const char *sha, const char *path, char *buf,
                 size_t len)
{
    char ext[16];
    file_ext(path ? path : "", ext, sizeof ext);
    int n = snprintf(buf, len, "%s/shipped-%s%s", w->scratch, sha, ext);
    return n < 0 || (size_t)n >= len ? -1 : 0;
}

/* Stores shipped content unless this sha256 is already here. Writes to a temporary name and
 * renames, so a copy that exists is always complete and verified. */
int geometry_receive(struct worker *w, const char *path, const char *sha, const char *b64,
                     size_t b64len, char *dst, size_t dstlen, char *err, size_t errlen)
{
    if (shipped_path(w, sha, path, dst, dstlen) != 0) {
        snprintf(err, errlen, "geometry content: the scratch folder's name is too long");
        return -1;
    }
    if (access(dst, F_OK) == 0)
        return 0;
    if (b64len / 4 * 3 > WORKER_MAX_GEOMETRY_BYTES + 3) {
        snprintf(err, errlen, "geometry content: larger than %u MiB",
                 WORKER_MAX_GEOMETRY_BYTES >> 20);
        return -1;
    }
    char *buf = malloc(b64len / 4 * 3 + 1);
    if (!buf) {
        snprintf(err, errlen, "geometry content: worker out of memory");
        return -1;
    }
    ssize_t len = base64_decode(b64, b64len, (unsigned char *)buf, NULL);
    if (len < 0) {
        free(buf);
        snprintf(err, errlen, "geometry content: invalid base64");
        return -1;
    }
    char hex[65];
    sha256_hex(buf, (size_t)len, hex);
    if (strcmp(hex, sha) != 0) {
        free(buf);
        snprintf(err, errlen, "geometry content: sha256 is %s, the request says %s", hex, sha);
        return -1;
    }
    char tmp[PATH_MAX + 8];
    snprintf(tmp, sizeof tmp, "%s.part", dst);
    int rc = io_write_file(tmp, buf, (size_t)len, O_TRUNC, 0600);
    free(buf);
    if (rc == 0 && rename(tmp, dst) != 0)
        rc = -errno;
    if (rc != 0) {
        snprintf(err, errlen, "geometry content: cannot store it in the worker's scratch "
                 "folder: %s", strerror(-rc));
        unlink(tmp);
        return -1;
    }
    return 0;
}

/* Removes the shipped copies when the worker ends (the scratch folder must be empty to go). */
static void shipped_remove_all(struct worker *w)
{
    char pattern[PATH_MAX];
    snprintf(pattern, sizeof pattern, "%s", w->scratch);
    DIR *d = opendir(pattern);
    if (!d)
        return;
    struct dirent *e;
    while ((e = readdir(d)))
        if (!strncmp(e->d_name, "shipped-", 8)) {
            char p[PATH_MAX + 300];
            snprintf(p, sizeof p, "%s/%s", w->scratch, e->d_name);
            unlink(p);
        }
    closedir(d);
}

void worker_scratch_remove(struct worker *w)
{
    zygote_spare_stop();
    while (w->ncache)
        geometry_drop(w, w->ncache - 1);
    if (w->scratch[0]) {
        shipped_remove_all(w);
        rmdir(w->scratch);
    }
}
