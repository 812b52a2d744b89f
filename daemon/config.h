/* config.h: meshtuned's own configuration — where it listens, where its state lives, which
 * geometry directories a request may name, the token for non-loopback listeners, and limits.
 * (Which mesher workers exist is adapters_config.h's business.)
 */
#ifndef DAEMON_CONFIG_H
#define DAEMON_CONFIG_H

#include <stddef.h>

#include "../util/batch.h"

/* --worker-policy and --worker-affinity not given (README "Workers yield to the daemon"): a
 * daemon that leads a session of its own (systemd starts it so) keeps its workers in that
 * session under DAEMON_WORKER_POLICY_ALONE, so its loop always comes first, and gives each
 * worker of an adapter with 2 to as many instances as it has CPUs a CPU of its own (a CPU that
 * runs only SCHED_IDLE tasks counts as idle where the kernel places a waking or forked task,
 * so unpinned, a second worker's mesh was put beside the first one's while the other CPU
 * idled); a daemon that shares its session with other work (a shell's, a script's) starts each
 * worker in a session of its own under SCHED_OTHER, unpinned, so that neither that work nor the
 * meshing starves the other. bench/bench_pool.c measures the workers as the first. */
#define DAEMON_WORKER_POLICY_AUTO (-1)
#define DAEMON_WORKER_POLICY_ALONE BATCH_POLICY_IDLE
#define DAEMON_WORKER_AFFINITY_AUTO (-1)
#define DAEMON_WORKER_AFFINITY_NONE 0
#define DAEMON_WORKER_AFFINITY_SPREAD 1

struct daemon_limits {
    size_t max_line;           /* bytes per request line (= request size) */
    size_t max_geometry;       /* decoded geometry bytes */
    size_t max_connections;
    size_t max_queued_jobs;    /* queued + running over all projects */
    size_t max_jobs_per_project;
    size_t max_watches;        /* job.watch subscriptions per connection */
    size_t max_output;         /* unread output bytes per connection before it is closed */
    size_t max_memory;         /* bytes all connections together may hold (framer buffers,
                                * queued output): the one that would pass it is refused */
    size_t auth_timeout_ms;    /* on a listener that needs a token: how long a connection may
                                * go without authenticating before it is closed */
};

struct daemon_config {
    char **listen; /* "HOST:PORT" or "unix:PATH"; owned */
    size_t nlisten;
    char *state_dir;     /* geometries, meshes and (by default) the database */
    char *database;      /* SQLite file */
    char *adapters_file; /* adapter registry (NULL: built-ins only) */
    char *worker_dir;    /* where meshtune-worker-* live (NULL: next to meshtuned) */
    char **geometry_dirs; /* directories job.submit may name geometry paths under; owned */
    size_t ngeometry_dirs;
    char *token_file;
    char *token; /* the token file's content, trailing newline removed */
    char *port_file; /* written with the bound TCP port once listening (tests, scripts) */
    struct daemon_limits limits;
    int verbose; /* --verbose: workers log their mesher's progress (adapter_entry.verbose) */
    int worker_batch; /* --worker-policy: BATCH_POLICY_IDLE, _BATCH or _NONE (normal)
                       * (adapter_entry.batch); DAEMON_WORKER_POLICY_AUTO by default */
    int worker_nice;  /* --worker-nice: the workers this much nicer (1..19); 0 (default) at
                       * the daemon's (adapter_entry.nice) */
    int worker_affinity; /* --worker-affinity: DAEMON_WORKER_AFFINITY_SPREAD or _NONE
                          * (adapter_entry.spread_cpus); DAEMON_WORKER_AFFINITY_AUTO by default */
};

/* Defaults: listen 127.0.0.1:7878, state dir /var/lib/meshtuned (or $STATE_DIRECTORY, which
 * systemd sets), database STATE_DIR/meshtuned.db, limits as in proto/PROTOCOL.md, the
 * workers' policy and CPUs by the rule above DAEMON_WORKER_POLICY_AUTO, at the daemon's nice. */
void daemon_config_init(struct daemon_config *c);

/* BATCH_POLICY_* for a --worker-policy value ("idle", "batch", "normal"), -1 for anything
 * else (NULL too). */
int daemon_config_worker_policy(const char *name);

/* DAEMON_WORKER_AFFINITY_SPREAD for a --worker-affinity value of "spread", _NONE for "none",
 * -1 for anything else (NULL too). */
int daemon_config_worker_affinity(const char *name);

/* How the workers run (the rule above DAEMON_WORKER_POLICY_AUTO): their BATCH_POLICY_* in
 * *policy, in *spread_cpus 1 when each worker of an adapter gets a CPU of its own
 * (pool.c decides which, and whether the adapter's instances fit), and in *own_sessions 1 when
 * each starts in a session of its own, for a daemon that leads its own session
 * (`leads_session`) or not. `launched`: the workers start through a launcher (ssh, srun), on
 * CPUs that are not the daemon's: never spread. */
void daemon_config_workers(const struct daemon_config *c, int leads_session, int launched,
                           int *policy, int *spread_cpus, int *own_sessions);
void daemon_config_free(struct daemon_config *c);

/* Reads a JSON config file over the current values. Unknown fields, wrong types and bad
 * values are refused with a message naming the file and the field. */
int daemon_config_load(struct daemon_config *c, const char *path, char *err, size_t errlen);

/* Applies command-line options (after the config file). Returns 0, 1 when --help was printed,
 * or -1 with a message. */
int daemon_config_args(struct daemon_config *c, int argc, char **argv, char *err, size_t errlen);

/* Finishes the config: reads the token file, fills in the database path, refuses a
 * non-loopback listener without a token. */
int daemon_config_finish(struct daemon_config *c, char *err, size_t errlen);

/* Whether a "HOST:PORT" listen address is loopback (127.0.0.0/8, ::1, localhost) or a Unix
 * socket. */
int daemon_config_is_local(const char *listen);

#endif
