/* adapters_config.h: the adapter registry — which worker programs the pool may start, and how.
 *
 * Parses the operator's JSON registry file (format in adapters/PROTOCOL.md, "Adapter registry")
 * and always provides the built-in adapters (the Makefile's ADAPTERS_BUILTIN: gmsh, netgen), so
 * the daemon works with no config at all. It only describes workers; starting, feeding and
 * restarting them is daemon/pool.c's job. No libuv here.
 */
#ifndef DAEMON_ADAPTERS_CONFIG_H
#define DAEMON_ADAPTERS_CONFIG_H

#include <stddef.h>
#include <stdint.h>

#include <jansson.h>

#define ADAPTERS_CONFIG_DEFAULT_INSTANCES 1
#define ADAPTERS_CONFIG_DEFAULT_TIMEOUT_MS 30000
/* How long a worker lets a geometry load (its own process, adapters/PROTOCOL.md). */
#define ADAPTERS_CONFIG_DEFAULT_LOAD_TIMEOUT_MS 5000
/* The memory an evaluation or a geometry load may add to its process when the adapter's entry
 * gives no "memory_limit" (0 there: none): 2 GiB, or less so that all of the adapter's
 * instances together take at most half the machine's memory. Without one, a six-line .geo
 * whose macro doubles a string could take all of it within the load's time. */
#define ADAPTERS_CONFIG_DEFAULT_MEMORY_LIMIT ((uint64_t)2 << 30)
/* Who the worker's geometry processes become when the worker runs as root. */
#define ADAPTERS_CONFIG_DEFAULT_USER "nobody"
/* What the pool adds to an adapter's timeout before it kills the worker itself: the worker
 * enforces `timeout_ms` on its own meshing child and answers "timeout after N s"; the pool's
 * SIGTERM/SIGKILL is the backstop for a worker that stops answering altogether (a hung geometry
 * load, a stopped process). */
#define ADAPTERS_CONFIG_POOL_GRACE_MS 5000

/* Adapters with ship_geometry send the geometry's bytes in the request (base64) the first time
 * each worker process needs it: the largest geometry that can be shipped, and the request line
 * length the pool then asks its workers to accept (--max-line): base64 is 4/3 of the bytes,
 * plus room for the rest of the request. */
#define ADAPTERS_CONFIG_SHIP_MAX_GEOMETRY (32u << 20)
#define ADAPTERS_CONFIG_SHIP_MAX_LINE (ADAPTERS_CONFIG_SHIP_MAX_GEOMETRY / 3 * 4 + (1u << 20))

/* One registered adapter. Every string and array is owned by the entry. */
struct adapter_entry {
    char *name;       /* registry name, e.g. "gmsh"; unique in a config */
    char *executable; /* the worker program: absolute, or resolved against the config's folder */
    char **args;      /* extra arguments after the executable (not NULL-terminated) */
    size_t nargs;
    char **launcher;  /* argv prefix, e.g. {"ssh", "node3"}; nlauncher == 0 for none */
    size_t nlauncher;
    unsigned instances;    /* workers the pool keeps running for this adapter, >= 1 */
    unsigned timeout_ms;   /* per evaluation; enforced by the worker, backstopped by the pool */
    uint64_t memory_limit; /* bytes of address space per evaluation (RLIMIT_AS); 0 = none */
    unsigned load_timeout_ms; /* per geometry load; enforced by the worker */
    char *user;            /* the unprivileged user of the sandbox when the worker is root */
    json_t *space;         /* parameter space overrides (object) or NULL; owned reference */
    int ship_geometry;     /* 1: send geometry content to the workers (they cannot read the
                              daemon's files); "ship_geometry", default 1 when a launcher is set */
    int builtin;           /* 1 for the built-in entries (ADAPTERS_BUILTIN) */
    int verbose;           /* 1: the worker gets --verbose (the daemon's --verbose; set by the
                              daemon, not read from the file) */
    int batch;             /* BATCH_POLICY_BATCH or _IDLE: the worker gets --batch or
                              --idle (the daemon's --worker-policy) */
    int nice;              /* > 0: the worker gets --nice NICE (the daemon's --worker-nice);
                              both set by the daemon, not read from the file */
    int own_sessions;      /* 1: each worker starts in a session of its own (the daemon
                              shares its session with other work, config.h); set by the daemon */
    int spread_cpus;       /* 1: each worker of 2 to as many instances as the daemon has CPUs
                              runs on a CPU of its own (config.h, pool.c); set by the daemon */
    char *error;           /* why the entry cannot be used ("unknown field \"x\""), or NULL;
                              an entry with an error has a name and nothing else the pool
                              needs, and adapters.list shows it with this message */
};

struct adapters_config {
    struct adapter_entry *entries; /* owned */
    size_t n;
};

/* Builds the registry: the built-ins first, then the entries of the JSON file `path` (NULL: no
 * file). An entry named like a built-in replaces it. A bad entry (an unknown field, a wrong
 * type, a second entry of one name) does not fail the registry: it is kept with its `error`
 * (named "adapters[3]" when it has no usable name), so the good ones still serve and the bad one
 * can be shown. Only a file that is not {"adapters": [...]} fails as a whole. `worker_dir` is where the built-in worker
 * binaries live (meshtune-worker-gmsh, meshtune-worker-netgen); NULL means "the folder of the
 * running executable" (adapters_config_self_dir()). On error returns a negative code, writes
 * a message naming the file and the entry/field ("adapters.json: adapter "x": "instances" must
 * be an integer 1..64") into err, and leaves *cfg empty. */
int adapters_config_load(struct adapters_config *cfg, const char *path, const char *worker_dir,
                         char *err, size_t errlen);

/* The same from an already parsed JSON document (borrowed). `base_dir` resolves relative
 * executables (NULL: the current directory); `origin` names the source in messages. */
int adapters_config_parse(struct adapters_config *cfg, json_t *root, const char *base_dir,
                          const char *worker_dir, const char *origin, char *err, size_t errlen);

void adapters_config_free(struct adapters_config *cfg);

/* 1 when `a` and `b` start the same workers (every field but `error` equal), else 0. */
int adapters_config_entry_same(const struct adapter_entry *a, const struct adapter_entry *b);

/* Sets e->error to a copy of `msg` (the old one is freed). Returns 0 or -ENOMEM. */
int adapters_config_set_error(struct adapter_entry *e, const char *msg);

/* The usable entry (no `error`) called `name`, or NULL. Borrowed: valid until adapters_config_free(). */
const struct adapter_entry *adapters_config_find(const struct adapters_config *cfg,
                                                 const char *name);

/* The full argv to start one worker of `e`: launcher prefix, executable, args, then the limit
 * flags the worker understands (--timeout-ms N, --memory-limit BYTES, --load-timeout-ms N,
 * --user NAME, --max-line BYTES when it ships geometry, --verbose, --batch or --idle, --nice N,
 * --space JSON).
 * Returns a new NULL-terminated array (free with adapters_config_argv_free) or NULL when out of
 * memory. */
char **adapters_config_argv(const struct adapter_entry *e);
void adapters_config_argv_free(char **argv);

/* Writes the folder of the running executable (from /proc/self/exe) into buf. Returns 0 or a
 * negative errno-style code. */
int adapters_config_self_dir(char *buf, size_t len);

#endif
