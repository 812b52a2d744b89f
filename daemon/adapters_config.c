/* adapters_config.c: the adapter registry file (format in adapters/PROTOCOL.md). */
#include "adapters_config.h"

#include <errno.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../util/batch.h"

static void entry_free(struct adapter_entry *e)
{
    free(e->name);
    free(e->executable);
    free(e->user);
    for (size_t i = 0; i < e->nargs; i++)
        free(e->args[i]);
    free(e->args);
    for (size_t i = 0; i < e->nlauncher; i++)
        free(e->launcher[i]);
    free(e->launcher);
    json_decref(e->space);
    free(e->error);
    memset(e, 0, sizeof *e);
}

int adapters_config_set_error(struct adapter_entry *e, const char *msg)
{
    char *copy = strdup(msg);
    if (!copy)
        return -ENOMEM;
    free(e->error);
    e->error = copy;
    return 0;
}

static int strings_same(char **a, size_t na, char **b, size_t nb)
{
    if (na != nb)
        return 0;
    for (size_t i = 0; i < na; i++)
        if (strcmp(a[i], b[i]) != 0)
            return 0;
    return 1;
}

static int string_same(const char *a, const char *b)
{
    return a == b || (a && b && !strcmp(a, b));
}

int adapters_config_entry_same(const struct adapter_entry *a, const struct adapter_entry *b)
{
    return string_same(a->name, b->name) && string_same(a->executable, b->executable) &&
           strings_same(a->args, a->nargs, b->args, b->nargs) &&
           strings_same(a->launcher, a->nlauncher, b->launcher, b->nlauncher) &&
           a->instances == b->instances && a->timeout_ms == b->timeout_ms &&
           a->memory_limit == b->memory_limit && a->load_timeout_ms == b->load_timeout_ms &&
           string_same(a->user, b->user) && (a->space || b->space ? json_equal(a->space, b->space) : 1) &&
           a->ship_geometry == b->ship_geometry && a->builtin == b->builtin;
}

void adapters_config_free(struct adapters_config *cfg)
{
    for (size_t i = 0; i < cfg->n; i++)
        entry_free(&cfg->entries[i]);
    free(cfg->entries);
    cfg->entries = NULL;
    cfg->n = 0;
}

const struct adapter_entry *adapters_config_find(const struct adapters_config *cfg,
                                                 const char *name)
{
    for (size_t i = 0; i < cfg->n; i++)
        if (!cfg->entries[i].error && !strcmp(cfg->entries[i].name, name))
            return &cfg->entries[i];
    return NULL;
}

int adapters_config_self_dir(char *buf, size_t len)
{
    char path[PATH_MAX];
    ssize_t n = readlink("/proc/self/exe", path, sizeof path - 1);
    if (n < 0)
        return -errno;
    path[n] = '\0';
    char *slash = strrchr(path, '/');
    if (!slash)
        return -EINVAL;
    *slash = '\0';
    if ((size_t)snprintf(buf, len, "%s", path[0] ? path : "/") >= len)
        return -ENAMETOOLONG;
    return 0;
}

static char *join(const char *dir, const char *name)
{
    size_t n = strlen(dir) + strlen(name) + 2;
    char *s = malloc(n);
    if (s)
        snprintf(s, n, "%s/%s", dir, name);
    return s;
}

static struct adapter_entry *append(struct adapters_config *cfg)
{
    struct adapter_entry *e = realloc(cfg->entries, (cfg->n + 1) * sizeof *e);
    if (!e)
        return NULL;
    cfg->entries = e;
    memset(&e[cfg->n], 0, sizeof *e);
    return &e[cfg->n++];
}

/* The adapters the daemon offers with no registry entry: the Makefile's ADAPTERS_BUILTIN, so that
 * adding an adapter is its file and its name there, never a list here. */
#ifndef ADAPTERS_BUILTIN
#error "ADAPTERS_BUILTIN is the Makefile's list of built-in adapters, as C string literals"
#endif
static const char *const builtin_names[] = {ADAPTERS_BUILTIN};

/* ADAPTERS_CONFIG_DEFAULT_MEMORY_LIMIT for an adapter of `instances` workers. */
static uint64_t default_memory_limit(unsigned instances)
{
    long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGESIZE);
    uint64_t share;
    if (pages <= 0 || page <= 0 || instances == 0)
        return ADAPTERS_CONFIG_DEFAULT_MEMORY_LIMIT;
    share = (uint64_t)pages * (uint64_t)page / 2 / instances;
    return share < ADAPTERS_CONFIG_DEFAULT_MEMORY_LIMIT ? share
                                                        : ADAPTERS_CONFIG_DEFAULT_MEMORY_LIMIT;
}

static int add_builtin(struct adapters_config *cfg, const char *name, const char *dir)
{
    struct adapter_entry *e = append(cfg);
    if (!e)
        return -ENOMEM;
    char bin[64];
    snprintf(bin, sizeof bin, "meshtune-worker-%s", name);
    e->name = strdup(name);
    e->executable = join(dir, bin);
    /* One worker per core: a generation's candidates mesh in parallel with no config at all.
     * (Each worker holds one evaluation at a time; Gmsh runs single-threaded in it.) */
    long cpus = sysconf(_SC_NPROCESSORS_ONLN);
    e->instances = cpus < 1 ? 1 : cpus > 64 ? 64 : (unsigned)cpus;
    e->timeout_ms = ADAPTERS_CONFIG_DEFAULT_TIMEOUT_MS;
    e->load_timeout_ms = ADAPTERS_CONFIG_DEFAULT_LOAD_TIMEOUT_MS;
    e->memory_limit = default_memory_limit(e->instances);
    e->user = strdup(ADAPTERS_CONFIG_DEFAULT_USER);
    e->builtin = 1;
    return e->name && e->executable && e->user ? 0 : -ENOMEM;
}

/* Reads an array of strings into *out / *n. */
static int string_array(json_t *a, char ***out, size_t *n, const char *who, const char *field,
                        char *err, size_t errlen)
{
    *out = NULL;
    *n = 0;
    if (!a)
        return 0;
    if (!json_is_array(a)) {
        snprintf(err, errlen, "adapter \"%s\": \"%s\" must be an array of strings", who, field);
        return -EINVAL;
    }
    *out = calloc(json_array_size(a) + 1, sizeof **out);
    if (!*out)
        return -ENOMEM;
    size_t i;
    json_t *v;
    json_array_foreach(a, i, v) {
        if (!json_is_string(v)) {
            snprintf(err, errlen, "adapter \"%s\": \"%s\"[%zu] must be a string", who, field, i);
            return -EINVAL;
        }
        if (!((*out)[i] = strdup(json_string_value(v))))
            return -ENOMEM;
        (*n)++;
    }
    return 0;
}

static int parse_entry(struct adapter_entry *e, json_t *j, const char *base_dir,
                       const char *worker_dir, char *err, size_t errlen)
{
    static const char *const known[] = {"name", "executable", "args", "launcher", "instances",
                                        "timeout_ms", "memory_limit", "space",
                                        "ship_geometry", "load_timeout_ms", "user"};
    const char *name = json_string_value(json_object_get(j, "name"));
    if (!json_is_object(j) || !name || !*name) {
        snprintf(err, errlen, "every adapter needs a non-empty \"name\"");
        return -EINVAL;
    }
    if (!(e->name = strdup(name)))
        return -ENOMEM;
    const char *key;
    json_t *v;
    json_object_foreach(j, key, v) {
        int ok = 0;
        for (size_t i = 0; i < sizeof known / sizeof known[0]; i++)
            ok |= !strcmp(key, known[i]);
        if (!ok) {
            snprintf(err, errlen, "adapter \"%s\": unknown field \"%s\"", name, key);
            return -EINVAL;
        }
    }
    const char *exe = json_string_value(json_object_get(j, "executable"));
    if (!exe || !*exe) {
        snprintf(err, errlen, "adapter \"%s\": \"executable\" must be a non-empty string", name);
        return -EINVAL;
    }
    /* "dir/prog" is relative to the config file; a bare name is a meshtune worker next to the
     * daemon if one is there, else looked up in PATH when started. */
    if (exe[0] == '/')
        e->executable = strdup(exe);
    else if (strchr(exe, '/'))
        e->executable = join(base_dir ? base_dir : ".", exe);
    else {
        char *beside = join(worker_dir, exe);
        if (beside && access(beside, X_OK) == 0)
            e->executable = beside;
        else {
            free(beside);
            e->executable = strdup(exe);
        }
    }
    if (!e->executable)
        return -ENOMEM;
    int rc = string_array(json_object_get(j, "args"), &e->args, &e->nargs, name, "args", err,
                          errlen);
    if (!rc)
        rc = string_array(json_object_get(j, "launcher"), &e->launcher, &e->nlauncher, name,
                          "launcher", err, errlen);
    if (rc)
        return rc;
    json_t *inst = json_object_get(j, "instances"), *to = json_object_get(j, "timeout_ms");
    json_t *mem = json_object_get(j, "memory_limit"), *space = json_object_get(j, "space");
    e->instances = ADAPTERS_CONFIG_DEFAULT_INSTANCES;
    e->timeout_ms = ADAPTERS_CONFIG_DEFAULT_TIMEOUT_MS;
    e->load_timeout_ms = ADAPTERS_CONFIG_DEFAULT_LOAD_TIMEOUT_MS;
    json_t *lto = json_object_get(j, "load_timeout_ms"), *user = json_object_get(j, "user");
    if (lto && (!json_is_integer(lto) || json_integer_value(lto) < 1 ||
                json_integer_value(lto) > 24 * 3600 * 1000)) {
        snprintf(err, errlen, "adapter \"%s\": \"load_timeout_ms\" must be an integer "
                 "1..86400000", name);
        return -EINVAL;
    }
    /* A user name as useradd spells one; never root, which would undo the sandbox. */
    const char *uname = json_string_value(user);
    int user_ok = uname && *uname && strlen(uname) < 32 && strcmp(uname, "root") != 0 &&
                  uname[0] != '-';
    for (const char *c = uname; user_ok && *c; c++)
        user_ok = (*c >= 'a' && *c <= 'z') || (*c >= 'A' && *c <= 'Z') ||
                  (*c >= '0' && *c <= '9') || *c == '_' || *c == '-' || *c == '.';
    if (user && !user_ok) {
        snprintf(err, errlen, "adapter \"%s\": \"user\" must name an unprivileged user "
                 "(letters, digits, _ . -; not root)", name);
        return -EINVAL;
    }
    if (lto)
        e->load_timeout_ms = (unsigned)json_integer_value(lto);
    if (!(e->user = strdup(uname ? uname : ADAPTERS_CONFIG_DEFAULT_USER)))
        return -ENOMEM;
    if (inst && (!json_is_integer(inst) || json_integer_value(inst) < 1 ||
                 json_integer_value(inst) > 64)) {
        snprintf(err, errlen, "adapter \"%s\": \"instances\" must be an integer 1..64", name);
        return -EINVAL;
    }
    if (to && (!json_is_integer(to) || json_integer_value(to) < 1 ||
               json_integer_value(to) > 24 * 3600 * 1000)) {
        snprintf(err, errlen, "adapter \"%s\": \"timeout_ms\" must be an integer "
                 "1..86400000", name);
        return -EINVAL;
    }
    if (mem && (!json_is_integer(mem) || json_integer_value(mem) < 0)) {
        snprintf(err, errlen, "adapter \"%s\": \"memory_limit\" must be a number of bytes "
                 ">= 0", name);
        return -EINVAL;
    }
    json_t *ship = json_object_get(j, "ship_geometry");
    if (ship && !json_is_boolean(ship)) {
        snprintf(err, errlen, "adapter \"%s\": \"ship_geometry\" must be true or false", name);
        return -EINVAL;
    }
    /* A launcher usually means another machine, which does not see the daemon's files; a
     * cluster with a shared file system can say "ship_geometry": false. */
    e->ship_geometry = ship ? json_is_true(ship) : e->nlauncher > 0;
    if (space && !json_is_object(space)) {
        snprintf(err, errlen, "adapter \"%s\": \"space\" must be an object of parameter "
                 "overrides", name);
        return -EINVAL;
    }
    if (inst)
        e->instances = (unsigned)json_integer_value(inst);
    if (to)
        e->timeout_ms = (unsigned)json_integer_value(to);
    e->memory_limit = mem ? (uint64_t)json_integer_value(mem)
                          : default_memory_limit(e->instances);
    if (space)
        e->space = json_incref(space);
    return 0;
}

int adapters_config_parse(struct adapters_config *cfg, json_t *root, const char *base_dir,
                          const char *worker_dir, const char *origin, char *err, size_t errlen)
{
    char self[PATH_MAX];
    char msg[768] = "";
    int rc = 0;
    cfg->entries = NULL;
    cfg->n = 0;
    if (!worker_dir) {
        if (adapters_config_self_dir(self, sizeof self) != 0)
            snprintf(self, sizeof self, ".");
        worker_dir = self;
    }
    for (size_t i = 0; i < sizeof builtin_names / sizeof builtin_names[0]; i++)
        if ((rc = add_builtin(cfg, builtin_names[i], worker_dir)) != 0)
            goto fail;
    if (!root)
        return 0;
    json_t *list = json_object_get(root, "adapters");
    if (!json_is_object(root) || !json_is_array(list) || json_object_size(root) != 1) {
        snprintf(msg, sizeof msg, "expected {\"adapters\": [ ... ]}");
        rc = -EINVAL;
        goto fail;
    }
    size_t i;
    json_t *j;
    json_array_foreach(list, i, j) {
        struct adapter_entry e;
        memset(&e, 0, sizeof e);
        msg[0] = '\0';
        rc = parse_entry(&e, j, base_dir, worker_dir, msg, sizeof msg);
        if (rc == -ENOMEM) {
            entry_free(&e);
            snprintf(msg, sizeof msg, "out of memory");
            goto fail;
        }
        struct adapter_entry *old =
            e.name ? (struct adapter_entry *)adapters_config_find(cfg, e.name) : NULL;
        if (rc == 0 && old && !old->builtin) {
            snprintf(msg, sizeof msg, "adapter \"%s\" is defined twice", e.name);
            rc = -EINVAL;
        }
        if (rc != 0) {
            /* Kept as its name and its error alone: it starts nothing. */
            char label[32], *name = e.name;
            e.name = NULL;
            entry_free(&e);
            snprintf(label, sizeof label, "adapters[%zu]", i);
            e.name = name ? name : strdup(label);
            size_t n = strlen(origin ? origin : "adapters config") + strlen(msg) + 16;
            if ((e.error = malloc(n)))
                snprintf(e.error, n, "%s: %s", origin ? origin : "adapters config",
                         msg[0] ? msg : "invalid entry");
            old = NULL; /* a bad entry never replaces a built-in */
            if (!e.name || !e.error) {
                entry_free(&e);
                snprintf(msg, sizeof msg, "out of memory");
                rc = -ENOMEM;
                goto fail;
            }
            rc = 0;
        }
        if (old) {
            entry_free(old);
            *old = e;
        } else {
            struct adapter_entry *slot = append(cfg);
            if (!slot) {
                entry_free(&e);
                rc = -ENOMEM;
                snprintf(msg, sizeof msg, "out of memory");
                goto fail;
            }
            *slot = e;
        }
    }
    return 0;
fail:
    snprintf(err, errlen, "%s: %s", origin ? origin : "adapters config",
             msg[0] ? msg : "out of memory");
    adapters_config_free(cfg);
    return rc;
}

int adapters_config_load(struct adapters_config *cfg, const char *path, const char *worker_dir,
                         char *err, size_t errlen)
{
    if (!path)
        return adapters_config_parse(cfg, NULL, NULL, worker_dir, NULL, err, errlen);
    json_error_t je;
    json_t *root = json_load_file(path, JSON_REJECT_DUPLICATES, &je);
    cfg->entries = NULL;
    cfg->n = 0;
    if (!root) {
        snprintf(err, errlen, "%s: line %d: %s", path, je.line, je.text);
        return -EINVAL;
    }
    char *dir = strdup(path);
    if (!dir) {
        json_decref(root);
        snprintf(err, errlen, "out of memory");
        return -ENOMEM;
    }
    char *slash = strrchr(dir, '/');
    const char *base = ".";
    if (slash) {
        *slash = '\0';
        base = dir[0] ? dir : "/";
    }
    int rc = adapters_config_parse(cfg, root, base, worker_dir, path, err, errlen);
    free(dir);
    json_decref(root);
    return rc;
}

char **adapters_config_argv(const struct adapter_entry *e)
{
    size_t n = e->nlauncher + 1 + e->nargs + 16 + 1;
    char **argv = calloc(n, sizeof *argv);
    if (!argv)
        return NULL;
    size_t k = 0;
    char num[32];
    for (size_t i = 0; i < e->nlauncher; i++)
        if (!(argv[k++] = strdup(e->launcher[i])))
            goto nomem;
    if (!(argv[k++] = strdup(e->executable)))
        goto nomem;
    for (size_t i = 0; i < e->nargs; i++)
        if (!(argv[k++] = strdup(e->args[i])))
            goto nomem;
    snprintf(num, sizeof num, "%u", e->timeout_ms);
    if (!(argv[k++] = strdup("--timeout-ms")) || !(argv[k++] = strdup(num)))
        goto nomem;
    if (e->memory_limit) {
        snprintf(num, sizeof num, "%llu", (unsigned long long)e->memory_limit);
        if (!(argv[k++] = strdup("--memory-limit")) || !(argv[k++] = strdup(num)))
            goto nomem;
    }
    if (e->load_timeout_ms) {
        snprintf(num, sizeof num, "%u", e->load_timeout_ms);
        if (!(argv[k++] = strdup("--load-timeout-ms")) || !(argv[k++] = strdup(num)))
            goto nomem;
    }
    if (e->user && (!(argv[k++] = strdup("--user")) || !(argv[k++] = strdup(e->user))))
        goto nomem;
    if (e->ship_geometry) {
        /* The request line carries the geometry in base64 the first time. */
        snprintf(num, sizeof num, "%u", ADAPTERS_CONFIG_SHIP_MAX_LINE);
        if (!(argv[k++] = strdup("--max-line")) || !(argv[k++] = strdup(num)))
            goto nomem;
    }
    if (e->verbose && !(argv[k++] = strdup("--verbose")))
        goto nomem;
    if (e->batch != BATCH_POLICY_NONE &&
        !(argv[k++] = strdup(e->batch == BATCH_POLICY_IDLE ? "--idle" : "--batch")))
        goto nomem;
    if (e->nice > 0) {
        snprintf(num, sizeof num, "%d", e->nice);
        if (!(argv[k++] = strdup("--nice")) || !(argv[k++] = strdup(num)))
            goto nomem;
    }
    if (e->space) {
        if (!(argv[k++] = strdup("--space")) ||
            !(argv[k++] = json_dumps(e->space, JSON_COMPACT)))
            goto nomem;
    }
    return argv;
nomem:
    adapters_config_argv_free(argv);
    return NULL;
}

void adapters_config_argv_free(char **argv)
{
    if (!argv)
        return;
    for (size_t i = 0; argv[i]; i++)
        free(argv[i]);
    free(argv);
}
