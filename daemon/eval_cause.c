/* eval_cause.c: reading the cause of a failed evaluation (eval_cause.h). */
#include "eval_cause.h"

#include <string.h>

static const char *const cause_names[] = {"parameters", "geometry", "environment"};

const char *eval_cause_name(enum eval_cause c)
{
    return (unsigned)c < sizeof cause_names / sizeof cause_names[0] ? cause_names[c]
                                                                   : "environment";
}

/* Phrases that only an accident produces. strerror() texts first: they come from the worker's
 * own writes of the mesh (mesh/msh_write.c) and from the exec adapter's, so the wording is
 * glibc's. */
static const char *const environmental[] = {
    "No space left on device",
    "Disk quota exceeded",
    "Read-only file system",
    "Input/output error",
    "shutting down",
    "pool closed",
    "cannot fork",
    "worker out of memory",
    "the geometry's process died",
};

int eval_reason_environmental(const char *reason)
{
    size_t i;
    if (!reason)
        return 0;
    for (i = 0; i < sizeof environmental / sizeof environmental[0]; i++)
        if (strstr(reason, environmental[i]))
            return 1;
    /* The worker kills an evaluation itself only at its timeout or near its memory limit, and
     * says so ("timeout after 2 s", "memory limit exceeded ...: mesher crashed: SIGKILL"); a
     * SIGKILL or SIGTERM without either came from outside (an operator, the OOM killer, the
     * process group's SIGTERM at shutdown). */
    if ((strstr(reason, "SIGKILL") || strstr(reason, "SIGTERM")) && !strstr(reason, "timeout") &&
        !strstr(reason, "memory limit"))
        return 1;
    return 0;
}

int eval_reason_disk_full(const char *reason)
{
    return reason &&
           (strstr(reason, "No space left on device") || strstr(reason, "Disk quota exceeded"));
}

int eval_reason_worker_hang(const char *reason)
{
    static const char prefix[] = "timeout after ";
    return reason && !strncmp(reason, prefix, sizeof prefix - 1) && !strchr(reason, ';');
}

enum eval_cause eval_cause_of(const json_t *response, const char *reason)
{
    const json_t *c;
    const char *name;
    if (!response)
        return EVAL_CAUSE_ENVIRONMENT;
    c = json_object_get(response, "cause");
    if (!c)
        return eval_reason_environmental(reason) ? EVAL_CAUSE_ENVIRONMENT
                                                 : EVAL_CAUSE_PARAMETERS;
    name = json_string_value(c);
    if (name && !strcmp(name, "parameters"))
        return EVAL_CAUSE_PARAMETERS;
    if (name && !strcmp(name, "geometry"))
        return EVAL_CAUSE_GEOMETRY;
    return EVAL_CAUSE_ENVIRONMENT;
}

/* Token boundaries of a path inside a message: paths are quoted ('...'), followed by ":" or
 * ",", or stand between spaces. */
static int path_left_end(char c)
{
    return c == ' ' || c == '\t' || c == '\n' || c == '\'' || c == '"' || c == '`' || c == '(' ||
           c == '=';
}

static int path_right_end(char c)
{
    return c == '\0' || path_left_end(c) || c == ')' || c == ':' || c == ',' || c == ';';
}

/* Whether token [p, p + n) is an internal copy of the geometry. */
static int internal_copy(const char *p, size_t n, const char *hash)
{
    static const char scratch[] = "/meshtune-worker-";
    size_t hl = hash ? strlen(hash) : 0, sl = sizeof scratch - 1, i;
    for (i = 0; i < n; i++) {
        if (hl && i + hl <= n && !strncmp(p + i, hash, hl))
            return 1;
        if (i + sl <= n && !strncmp(p + i, scratch, sl))
            return 1;
    }
    return 0;
}

void eval_reason_rename(const char *reason, const char *hash, const char *name, char *out,
                        size_t outlen)
{
    size_t o = 0, nl = strlen(name);
    const char *p = reason ? reason : "";

    if (!outlen)
        return;
    while (*p) {
        const char *t = p;
        size_t n;
        while (*t && path_left_end(*t))
            t++;
        /* copy the separators */
        for (; p < t && o + 1 < outlen; p++)
            out[o++] = *p;
        p = t;
        n = 0;
        while (!path_right_end(p[n]))
            n++;
        if (n == 0) {
            /* a right-end character that is not a left end (":" "," ")" ";") */
            if (*p && o + 1 < outlen)
                out[o++] = *p;
            if (*p)
                p++;
            continue;
        }
        if (internal_copy(p, n, hash)) {
            size_t k = nl < outlen - 1 - o ? nl : outlen - 1 - o;
            memcpy(out + o, name, k);
            o += k;
        } else {
            size_t k = n < outlen - 1 - o ? n : outlen - 1 - o;
            memcpy(out + o, p, k);
            o += k;
        }
        p += n;
    }
    out[o] = '\0';
}
