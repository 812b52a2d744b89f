/* config.c: meshtuned's configuration file and command line (config.h). */
#include "config.h"

#include <errno.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <jansson.h>

#include "../util/batch.h"
#include "../util/file.h"

static char *xstrdup(const char *s)
{
    return s ? strdup(s) : NULL;
}

static void strv_free(char **v, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++)
        free(v[i]);
    free(v);
}

/* Empties a list, ready to be filled again. */
static void strv_clear(char ***v, size_t *n)
{
    strv_free(*v, *n);
    *v = NULL;
    *n = 0;
}

/* Start-up runs out of memory only when something is badly wrong: say so and stop. */
static int oom(char *err, size_t errlen)
{
    snprintf(err, errlen, "out of memory");
    return -1;
}

/* *dst = a copy of v (the old value freed); -1 with a message when out of memory. */
static int set_copy(char **dst, const char *v, char *err, size_t errlen)
{
    char *copy = strdup(v);
    if (!copy)
        return oom(err, errlen);
    free(*dst);
    *dst = copy;
    return 0;
}

static int strv_push(char ***v, size_t *n, const char *s)
{
    char **nv = realloc(*v, (*n + 1) * sizeof(char *));
    if (!nv)
        return -1;
    *v = nv;
    if (!(nv[*n] = xstrdup(s)))
        return -1;
    (*n)++;
    return 0;
}

/* A repeatable option (--listen, --geometry-dir): its first use on the command line replaces
 * the config file's list, the next ones add to it; *given counts the uses. -1 out of memory. */
static int strv_opt(char ***v, size_t *n, int *given, const char *s)
{
    if (!(*given)++)
        strv_clear(v, n);
    return strv_push(v, n, s);
}

void daemon_config_workers(const struct daemon_config *c, int leads_session, int launched,
                           int *policy, int *spread_cpus, int *own_sessions)
{
    *own_sessions = !leads_session;
    *policy = c->worker_batch != DAEMON_WORKER_POLICY_AUTO ? c->worker_batch
              : leads_session                              ? DAEMON_WORKER_POLICY_ALONE
                                                           : BATCH_POLICY_NONE;
    *spread_cpus = !launched && (c->worker_affinity != DAEMON_WORKER_AFFINITY_AUTO
                                     ? c->worker_affinity == DAEMON_WORKER_AFFINITY_SPREAD
                                     : leads_session);
}

int daemon_config_worker_affinity(const char *v)
{
    return !v                     ? -1
           : !strcmp(v, "spread") ? DAEMON_WORKER_AFFINITY_SPREAD
           : !strcmp(v, "none")   ? DAEMON_WORKER_AFFINITY_NONE
                                  : -1;
}

int daemon_config_worker_policy(const char *v)
{
    return !v                     ? -1
           : !strcmp(v, "batch")  ? BATCH_POLICY_BATCH
           : !strcmp(v, "idle")   ? BATCH_POLICY_IDLE
           : !strcmp(v, "normal") ? BATCH_POLICY_NONE
                                  : -1;
}

void daemon_config_init(struct daemon_config *c)
{
    const char *sd = getenv("STATE_DIRECTORY");
    memset(c, 0, sizeof(*c));
    c->state_dir = xstrdup(sd && *sd ? sd : "/var/lib/meshtuned");
    c->worker_batch = DAEMON_WORKER_POLICY_AUTO;
    c->worker_affinity = DAEMON_WORKER_AFFINITY_AUTO;
    c->limits.max_line = 16u << 20;
    c->limits.max_geometry = 8u << 20;
    c->limits.max_connections = 256;
    c->limits.max_queued_jobs = 64;
    c->limits.max_jobs_per_project = 16;
    c->limits.max_watches = 16;
    c->limits.max_output = 64u << 20;
    /* Not max_connections x (max_line + max_output), 20 GiB: a few clients at their limits
     * fit, and the next one is told why it is refused instead of the daemon being killed. */
    c->limits.max_memory = (size_t)1 << 30;
    c->limits.auth_timeout_ms = 10000;
}

void daemon_config_free(struct daemon_config *c)
{
    strv_free(c->listen, c->nlisten);
    strv_free(c->geometry_dirs, c->ngeometry_dirs);
    free(c->state_dir);
    free(c->database);
    free(c->adapters_file);
    free(c->worker_dir);
    free(c->token_file);
    free(c->token);
    free(c->port_file);
    memset(c, 0, sizeof(*c));
}

static int set_string(char **dst, json_t *v, const char *path, const char *key, char *err,
                      size_t errlen)
{
    if (!json_is_string(v) || !*json_string_value(v)) {
        snprintf(err, errlen, "%s: %s: expected a non-empty string", path, key);
        return -1;
    }
    return set_copy(dst, json_string_value(v), err, errlen);
}

static int set_strings(char ***dst, size_t *n, json_t *v, const char *path, const char *key,
                       char *err, size_t errlen)
{
    size_t i;
    json_t *e;
    if (json_is_string(v)) {
        strv_clear(dst, n);
        return strv_push(dst, n, json_string_value(v)) < 0 ? oom(err, errlen) : 0;
    }
    if (!json_is_array(v)) {
        snprintf(err, errlen, "%s: %s: expected a string or an array of strings", path, key);
        return -1;
    }
    strv_clear(dst, n);
    json_array_foreach(v, i, e) {
        if (!json_is_string(e) || !*json_string_value(e)) {
            snprintf(err, errlen, "%s: %s[%zu]: expected a non-empty string", path, key, i);
            return -1;
        }
        if (strv_push(dst, n, json_string_value(e)) < 0)
            return oom(err, errlen);
    }
    return 0;
}

static int load_limits(struct daemon_limits *l, json_t *o, const char *path, char *err,
                       size_t errlen)
{
    static const struct {
        const char *name;
        size_t offset;
        json_int_t min, max;
    } fields[] = {
        {"max_line", offsetof(struct daemon_limits, max_line), 1024, (json_int_t)1 << 30},
        {"max_geometry", offsetof(struct daemon_limits, max_geometry), 1, (json_int_t)1 << 30},
        {"max_connections", offsetof(struct daemon_limits, max_connections), 1, 100000},
        {"max_queued_jobs", offsetof(struct daemon_limits, max_queued_jobs), 1, 100000},
        {"max_jobs_per_project", offsetof(struct daemon_limits, max_jobs_per_project), 1, 100000},
        {"max_watches", offsetof(struct daemon_limits, max_watches), 1, 10000},
        {"max_output", offsetof(struct daemon_limits, max_output), 4096, (json_int_t)1 << 34},
        {"max_memory", offsetof(struct daemon_limits, max_memory), 65536, (json_int_t)1 << 40},
        {"auth_timeout_ms", offsetof(struct daemon_limits, auth_timeout_ms), 100, 3600000},
    };
    const char *key;
    json_t *v;
    if (!json_is_object(o)) {
        snprintf(err, errlen, "%s: limits: expected an object", path);
        return -1;
    }
    json_object_foreach(o, key, v) {
        size_t i;
        for (i = 0; i < sizeof(fields) / sizeof(fields[0]); i++)
            if (!strcmp(key, fields[i].name))
                break;
        if (i == sizeof(fields) / sizeof(fields[0])) {
            snprintf(err, errlen, "%s: limits.%s: unknown limit", path, key);
            return -1;
        }
        if (!json_is_integer(v) || json_integer_value(v) < fields[i].min ||
            json_integer_value(v) > fields[i].max) {
            snprintf(err, errlen, "%s: limits.%s: expected an integer %lld..%lld", path, key,
                     (long long)fields[i].min, (long long)fields[i].max);
            return -1;
        }
        *(size_t *)((char *)l + fields[i].offset) = (size_t)json_integer_value(v);
    }
    return 0;
}

int daemon_config_load(struct daemon_config *c, const char *path, char *err, size_t errlen)
{
    json_error_t je;
    json_t *root = json_load_file(path, JSON_REJECT_DUPLICATES, &je), *v;
    const char *key;
    int rc = -1;

    if (!root) {
        snprintf(err, errlen, "%s:%d:%d: %s", path, je.line, je.column, je.text);
        return -1;
    }
    if (!json_is_object(root)) {
        snprintf(err, errlen, "%s: expected a JSON object", path);
        goto out;
    }
    json_object_foreach(root, key, v) {
        if (!strcmp(key, "listen")) {
            if (set_strings(&c->listen, &c->nlisten, v, path, key, err, errlen) < 0)
                goto out;
        } else if (!strcmp(key, "geometry_dirs")) {
            if (set_strings(&c->geometry_dirs, &c->ngeometry_dirs, v, path, key, err, errlen) <
                0)
                goto out;
        } else if (!strcmp(key, "state_dir")) {
            if (set_string(&c->state_dir, v, path, key, err, errlen) < 0)
                goto out;
        } else if (!strcmp(key, "database")) {
            if (set_string(&c->database, v, path, key, err, errlen) < 0)
                goto out;
        } else if (!strcmp(key, "adapters")) {
            if (set_string(&c->adapters_file, v, path, key, err, errlen) < 0)
                goto out;
        } else if (!strcmp(key, "worker_dir")) {
            if (set_string(&c->worker_dir, v, path, key, err, errlen) < 0)
                goto out;
        } else if (!strcmp(key, "token_file")) {
            if (set_string(&c->token_file, v, path, key, err, errlen) < 0)
                goto out;
        } else if (!strcmp(key, "limits")) {
            if (load_limits(&c->limits, v, path, err, errlen) < 0)
                goto out;
        } else if (!strcmp(key, "worker_policy")) {
            if ((c->worker_batch = daemon_config_worker_policy(json_string_value(v))) < 0) {
                snprintf(err, errlen,
                         "%s: worker_policy: expected \"batch\", \"idle\" or \"normal\"",
                         path);
                goto out;
            }
        } else if (!strcmp(key, "worker_nice")) {
            if (!json_is_integer(v) || json_integer_value(v) < 0 ||
                json_integer_value(v) > 19) {
                snprintf(err, errlen, "%s: worker_nice: expected an integer 0..19", path);
                goto out;
            }
            c->worker_nice = (int)json_integer_value(v);
        } else if (!strcmp(key, "worker_affinity")) {
            int a = daemon_config_worker_affinity(json_string_value(v));
            if (a < 0) {
                snprintf(err, errlen, "%s: worker_affinity: expected \"spread\" or \"none\"",
                         path);
                goto out;
            }
            c->worker_affinity = a;
        } else {
            snprintf(err, errlen,
                     "%s: %s: unknown field (listen, state_dir, database, adapters, worker_dir, "
                     "geometry_dirs, token_file, limits, worker_policy, worker_nice, "
                     "worker_affinity)",
                     path, key);
            goto out;
        }
    }
    rc = 0;
out:
    json_decref(root);
    return rc;
}

static void usage(void)
{
    printf("usage: meshtuned [--config FILE] [--listen HOST:PORT|unix:PATH]... [--state-dir DIR]\n"
           "                 [--db FILE] [--adapters FILE] [--worker-dir DIR]\n"
           "                 [--geometry-dir DIR]... [--token-file FILE] [--port-file FILE]\n"
           "                 [--worker-policy batch|idle|normal] [--worker-nice N]\n"
           "                 [--worker-affinity spread|none]\n"
           "                 [--verbose]\n"
           "Listens for JSON-RPC requests (proto/PROTOCOL.md), 127.0.0.1:7878 by default.\n"
           "Options override the config file; --listen and --geometry-dir may repeat.\n"
           "--worker-policy: the mesher workers, with their geometry processes, evaluation\n"
           "children and meshers, run under SCHED_IDLE (idle: the daemon's loop and anything\n"
           "else in the daemon's session take a CPU from a mesh at once), SCHED_BATCH (batch:\n"
           "their wakeups never preempt the daemon) or SCHED_OTHER (normal: as the daemon).\n"
           "--worker-affinity spread: each worker of an adapter with 2 to as many instances as\n"
           "the daemon has CPUs runs on a CPU of its own; none: wherever the kernel puts it.\n"
           "By default idle and spread, in the daemon's session, when the daemon leads a\n"
           "session of its own (systemd, setsid); otherwise normal and unpinned, each worker\n"
           "in a session of its own, so that other work in the daemon's session and the\n"
           "meshing do not starve each other. Workers started through a launcher are never\n"
           "pinned. README says what each costs.\n"
           "--worker-nice N (1..19, default 0): also N steps nicer than the daemon.\n"
           "--verbose: the workers log their mesher's progress messages too (Gmsh's Info\n"
           "lines); by default only its warnings and errors reach the log.\n"
           "SIGHUP reloads the adapter registry (--adapters FILE).\n");
}

int daemon_config_args(struct daemon_config *c, int argc, char **argv, char *err, size_t errlen)
{
    int i, listen_given = 0, dirs_given = 0;

    /* --config first, so that the other options override it whatever their order. */
    for (i = 1; i < argc; i++)
        if (!strcmp(argv[i], "--config")) {
            if (i + 1 >= argc) {
                snprintf(err, errlen, "--config: missing FILE");
                return -1;
            }
            if (daemon_config_load(c, argv[i + 1], err, errlen) < 0)
                return -1;
        }
    for (i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        char **dst = NULL;
        if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
            usage();
            return 1;
        }
        if (!strcmp(a, "--verbose")) {
            c->verbose = 1;
            continue;
        }
        if (!v) {
            snprintf(err, errlen, "%s: unknown option or missing value", a);
            return -1;
        }
        if (!strcmp(a, "--config")) {
            i++;
            continue;
        } else if (!strcmp(a, "--worker-policy")) {
            if ((c->worker_batch = daemon_config_worker_policy(v)) < 0) {
                snprintf(err, errlen, "--worker-policy: batch, idle or normal, not \"%s\"", v);
                return -1;
            }
            i++;
            continue;
        } else if (!strcmp(a, "--worker-affinity")) {
            int aff = daemon_config_worker_affinity(v);
            if (aff < 0) {
                snprintf(err, errlen, "--worker-affinity: spread or none, not \"%s\"", v);
                return -1;
            }
            c->worker_affinity = aff;
            i++;
            continue;
        } else if (!strcmp(a, "--worker-nice")) {
            char *end;
            long n = strtol(v, &end, 10);
            if (!*v || *end || n < 0 || n > 19) {
                snprintf(err, errlen, "--worker-nice: expected an integer 0..19, not \"%s\"", v);
                return -1;
            }
            c->worker_nice = (int)n;
            i++;
            continue;
        } else if (!strcmp(a, "--listen")) {
            if (strv_opt(&c->listen, &c->nlisten, &listen_given, v) < 0)
                return oom(err, errlen);
            i++;
            continue;
        } else if (!strcmp(a, "--geometry-dir")) {
            if (strv_opt(&c->geometry_dirs, &c->ngeometry_dirs, &dirs_given, v) < 0)
                return oom(err, errlen);
            i++;
            continue;
        } else if (!strcmp(a, "--state-dir"))
            dst = &c->state_dir;
        else if (!strcmp(a, "--db"))
            dst = &c->database;
        else if (!strcmp(a, "--adapters"))
            dst = &c->adapters_file;
        else if (!strcmp(a, "--worker-dir"))
            dst = &c->worker_dir;
        else if (!strcmp(a, "--token-file"))
            dst = &c->token_file;
        else if (!strcmp(a, "--port-file"))
            dst = &c->port_file;
        else {
            snprintf(err, errlen, "%s: unknown option (see --help)", a);
            return -1;
        }
        if (set_copy(dst, v, err, errlen) < 0)
            return -1;
        i++;
    }
    return 0;
}

int daemon_config_is_local(const char *listen)
{
    if (!strncmp(listen, "unix:", 5))
        return 1;
    return !strncmp(listen, "127.", 4) || !strncmp(listen, "[::1]:", 6) ||
           !strncmp(listen, "localhost:", 10);
}

/* A token longer than this is a wrong file, not a token. */
#define TOKEN_MAX 4096

static int read_token(struct daemon_config *c, char *err, size_t errlen)
{
    char *buf;
    size_t n;
    int rc = file_read(c->token_file, TOKEN_MAX, &buf, &n);
    if (rc < 0) {
        snprintf(err, errlen, "token_file %s: %s", c->token_file,
                 rc == -EFBIG ? "more than 4096 bytes: not a token file" : strerror(-rc));
        return -1;
    }
    while (n && (buf[n - 1] == '\n' || buf[n - 1] == '\r' || buf[n - 1] == ' '))
        buf[--n] = '\0';
    if (n < 16 || strlen(buf) != n) {
        snprintf(err, errlen, "token_file %s: the token must be at least 16 characters%s",
                 c->token_file, strlen(buf) != n ? ", without NUL bytes" : "");
        free(buf);
        return -1;
    }
    free(c->token);
    c->token = buf;
    return 0;
}

int daemon_config_finish(struct daemon_config *c, char *err, size_t errlen)
{
    size_t i;
    if (!c->state_dir)
        return oom(err, errlen); /* daemon_config_init's copy */
    if (!c->nlisten && strv_push(&c->listen, &c->nlisten, "127.0.0.1:7878") < 0)
        return oom(err, errlen);
    if (!c->database) {
        char buf[PATH_MAX];
        snprintf(buf, sizeof buf, "%s/meshtuned.db", c->state_dir);
        if (set_copy(&c->database, buf, err, errlen) < 0)
            return -1;
    }
    if (c->token_file && read_token(c, err, errlen) < 0)
        return -1;
    for (i = 0; i < c->nlisten; i++)
        if (!daemon_config_is_local(c->listen[i]) && !c->token) {
            snprintf(err, errlen,
                     "listen %s: not a loopback address; listening there requires token_file",
                     c->listen[i]);
            return -1;
        }
    return 0;
}
