/* main.c: meshtuned — wires the config, the store, the worker pool, the scheduler and the
 * listeners onto one libuv loop, and owns start-up and shutdown order.
 *
 * Start-up: open the store (migrations), start the workers, learn each adapter's space from its
 * `describe` answer, resume unfinished jobs, then listen and tell systemd READY=1. Shutdown on
 * SIGTERM/SIGINT: stop accepting, refuse new jobs, checkpoint every job, stop the workers, close
 * the connections, exit 0. A second signal during shutdown exits at once (jobs resume from
 * their last checkpoint, like after a crash). SIGHUP reloads the adapter registry (reload_adapters).
 */
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <uv.h>

#include "adapters_config.h"
#include "config.h"
#include "methods.h"
#include "pool.h"
#include "scheduler.h"
#include "server.h"
#include "state_lock.h"
#include "store.h"

struct daemon;

/* One adapter's describe request: what its answer callback needs. The entry is looked up by
 * name when the answer comes (a reload may have replaced the registry meanwhile); a request
 * whose adapter a reload retired is `stale` and its answer is dropped. */
struct describe {
    struct daemon *d;
    char *name;
    int startup; /* counted in d->describing */
    int stale;
    struct describe *next;
};

struct daemon {
    uv_loop_t *loop;
    struct daemon_config cfg;
    struct adapters_config adapters;
    struct store *store;
    struct pool pool;
    struct sched *sched;
    struct server *server;
    struct methods methods;
    uv_signal_t sigterm, sigint, sighup;
    struct describe *describes; /* describe requests in flight (a list) */
    size_t describing;  /* describe answers still awaited before serving */
    int describe_failed;
    int stopping;
    int exit_code;
    int pool_closed, sched_closed, server_closed;
};

/* systemd's notify protocol: one datagram to $NOTIFY_SOCKET ("@" means the abstract
 * namespace). A few lines instead of linking libsystemd. */
static void sd_notify_send(const char *msg)
{
    const char *path = getenv("NOTIFY_SOCKET");
    struct sockaddr_un sa;
    size_t n;
    int fd;

    if (!path || !*path || (n = strlen(path)) >= sizeof(sa.sun_path))
        return;
    memset(&sa, 0, sizeof(sa));
    sa.sun_family = AF_UNIX;
    memcpy(sa.sun_path, path, n);
    if (sa.sun_path[0] == '@')
        sa.sun_path[0] = '\0';
    fd = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (fd < 0)
        return;
    (void)sendto(fd, msg, strlen(msg), 0, (struct sockaddr *)&sa,
                 (socklen_t)(offsetof(struct sockaddr_un, sun_path) + n));
    close(fd);
}

static void maybe_exit(struct daemon *d)
{
    if (d->pool_closed && d->sched_closed && d->server_closed)
        uv_stop(d->loop);
}

static void on_pool_closed(struct pool *p)
{
    struct daemon *d = (struct daemon *)((char *)p - offsetof(struct daemon, pool));
    d->pool_closed = 1;
    maybe_exit(d);
}

static void on_sched_closed(void *data)
{
    struct daemon *d = data;
    d->sched = NULL;
    d->methods.sched = NULL;
    d->sched_closed = 1;
    maybe_exit(d);
}

static void on_server_closed(void *data)
{
    struct daemon *d = data;
    d->server_closed = 1;
    maybe_exit(d);
}

static void shutdown_begin(struct daemon *d)
{
    if (d->stopping)
        return;
    d->stopping = 1;
    d->methods.shutting_down = 1;
    sd_notify_send("STOPPING=1");
    fprintf(stderr, "meshtuned: shutting down: checkpointing jobs, stopping workers\n");
    if (d->server)
        server_stop_listening(d->server);
    /* The scheduler first: it checkpoints and stops dispatching, then the pool fails what is
     * still queued and lets in-flight evaluations end; answers arriving now are committed. */
    if (d->sched)
        sched_close(d->sched, on_sched_closed, d);
    else
        d->sched_closed = 1;
    pool_close(&d->pool, on_pool_closed);
    if (d->server)
        server_close(d->server, on_server_closed, d);
    else
        d->server_closed = 1;
    uv_close((uv_handle_t *)&d->sigterm, NULL);
    uv_close((uv_handle_t *)&d->sigint, NULL);
    uv_close((uv_handle_t *)&d->sighup, NULL);
}

static void on_signal(uv_signal_t *h, int signum)
{
    struct daemon *d = h->data;
    (void)signum;
    shutdown_begin(d);
}

static int start_serving(struct daemon *d)
{
    struct server_handlers handlers;
    char err[1024];
    int rc;

    if (sched_resume(d->sched, err, sizeof err) != 0)
        fprintf(stderr, "meshtuned: resuming jobs: %s\n", err);
    d->methods.cfg = &d->cfg;
    d->methods.sched = d->sched;
    d->methods.store = d->store;
    d->methods.pool = &d->pool;
    d->methods.adapters = &d->adapters;
    d->methods.loop = d->loop;
    d->methods.started_ms = uv_now(d->loop);
    methods_handlers(&d->methods, &handlers);
    rc = server_start(&d->server, d->loop, &d->cfg, &handlers, err, sizeof err);
    if (rc < 0) {
        fprintf(stderr, "meshtuned: %s\n", err);
        return rc;
    }
    if (d->cfg.port_file) {
        /* Written aside and renamed, so a reader never sees a partial number. */
        char tmp[4200];
        FILE *f;
        snprintf(tmp, sizeof tmp, "%s.tmp", d->cfg.port_file);
        int bad;
        f = fopen(tmp, "w");
        bad = !f;
        if (f) {
            bad = fprintf(f, "%d\n", server_port(d->server)) < 0;
            bad |= fclose(f) != 0;
        }
        /* A reader waiting for it would wait forever: say so (the daemon still serves). */
        if (bad || rename(tmp, d->cfg.port_file) != 0) {
            fprintf(stderr, "meshtuned: cannot write the port file %s: %s\n", d->cfg.port_file,
                    strerror(errno));
            unlink(tmp);
        }
    }
    fprintf(stderr, "meshtuned: listening on %s%s (port %d), database %s\n", d->cfg.listen[0],
            d->cfg.nlisten > 1 ? " and more" : "", server_port(d->server), d->cfg.database);
    sd_notify_send("READY=1\nSTATUS=serving");
    return 0;
}

static void describe_unlink(struct daemon *d, struct describe *req)
{
    for (struct describe **p = &d->describes; *p; p = &(*p)->next)
        if (*p == req) {
            *p = req->next;
            break;
        }
    free(req->name);
    free(req);
}

static void on_describe(const struct pool_result *r, void *data)
{
    struct describe *req = data;
    struct daemon *d = req->d;
    struct adapter_entry *e = req->stale ? NULL
        : (struct adapter_entry *)adapters_config_find(&d->adapters, req->name);
    int startup = req->startup;
    char err[512];

    if (!e) {
        /* Retired by a reload: its answer belongs to a registry entry that is gone. */
    } else if (r->status != POOL_OK) {
        /* An adapter whose worker cannot describe itself is left out; the others serve, and
         * adapters.list shows why (its error). */
        snprintf(err, sizeof err, "unavailable: %s", r->reason ? r->reason : "no answer");
        fprintf(stderr, "meshtuned: adapter %s %s\n", e->name, err);
        (void)adapters_config_set_error(e, err);
    } else if (sched_add_adapter(d->sched, e->name, r->response, e->instances, err,
                                 sizeof err) != 0) {
        fprintf(stderr, "meshtuned: adapter %s: %s\n", e->name, err);
        (void)adapters_config_set_error(e, err);
    } else if (!startup) {
        fprintf(stderr, "meshtuned: adapter %s added\n", e->name);
    }
    describe_unlink(d, req);
    if (startup && --d->describing == 0 && !d->stopping && start_serving(d) != 0) {
        d->exit_code = 1;
        shutdown_begin(d);
    }
}

/* Starts the workers of entry `e` and asks one to describe itself; the answer adds the adapter
 * to the scheduler (on_describe). A failure becomes the entry's error. */
static void adapter_start(struct daemon *d, struct adapter_entry *e, int startup)
{
    char err[1024];
    struct describe *req;
    json_t *op;

    e->verbose = d->cfg.verbose;
    daemon_config_workers(&d->cfg, getsid(0) == getpid(), e->nlauncher > 0, &e->batch,
                          &e->spread_cpus, &e->own_sessions);
    e->nice = d->cfg.worker_nice;
    if (pool_add(&d->pool, e, err, sizeof err) != 0) {
        fprintf(stderr, "meshtuned: adapter %s: %s\n", e->name, err);
        (void)adapters_config_set_error(e, err);
        return;
    }
    req = calloc(1, sizeof *req);
    op = json_pack("{s:s}", "op", "describe");
    if (!req || !(req->name = strdup(e->name)) || !op) {
        fprintf(stderr, "meshtuned: adapter %s: out of memory\n", e->name);
        (void)adapters_config_set_error(e, "out of memory");
        if (req)
            free(req->name);
        free(req);
        json_decref(op);
        return;
    }
    req->d = d;
    req->startup = startup;
    /* pool_submit steals op, also when it fails. */
    if (pool_submit(&d->pool, e->name, op, on_describe, req) != 0) {
        fprintf(stderr, "meshtuned: adapter %s: cannot ask it to describe itself\n", e->name);
        (void)adapters_config_set_error(e, "cannot ask it to describe itself");
        free(req->name);
        free(req);
        return;
    }
    req->next = d->describes;
    d->describes = req;
    if (startup)
        d->describing++;
}

/* SIGHUP: reads the registry again. What the scheduler knows (an adapter that described
 * itself, which jobs may be using) stays as it runs until restart, even when its entry changed
 * or went: swapping the workers and parameter space under queued jobs is not done, and the log
 * says so. Everything else follows the file: a new entry starts, an entry that failed before
 * (a missing program, a bad field, a worker that could not describe itself) is tried again,
 * and a removed one that never served goes. A file that cannot be read keeps the registry. */
static void reload_adapters(struct daemon *d)
{
    struct adapters_config next;
    char err[2048];

    if (adapters_config_load(&next, d->cfg.adapters_file, d->cfg.worker_dir, err,
                             sizeof err) != 0) {
        fprintf(stderr, "meshtuned: SIGHUP: registry not reloaded, the adapters stay as they "
                "are: %s\n", err);
        return;
    }
    fprintf(stderr, "meshtuned: SIGHUP: reloading the adapter registry%s%s\n",
            d->cfg.adapters_file ? " " : "", d->cfg.adapters_file ? d->cfg.adapters_file : "");
    /* Old entries: kept where the scheduler uses them, retired from the pool otherwise (a
     * worker that never described itself; pool_retire ignores a name it does not hold). */
    for (size_t i = 0; i < d->adapters.n; i++) {
        struct adapter_entry *old = &d->adapters.entries[i];
        struct adapter_entry *now = (struct adapter_entry *)adapters_config_find(&next, old->name);
        if (sched_find_adapter(d->sched, old->name)) {
            if (!old->error && (!now || !adapters_config_entry_same(old, now)))
                fprintf(stderr, "meshtuned: adapter %s %s: its running workers and parameter "
                        "space are kept until the daemon restarts\n", old->name,
                        now ? "changed in the registry" : "removed from the registry or refused");
            continue;
        }
        for (struct describe *q = d->describes; q; q = q->next)
            if (!strcmp(q->name, old->name))
                q->stale = 1;
        (void)pool_retire(&d->pool, old->name);
    }
    /* The running ones move into the new registry as they are; the rest start. */
    for (size_t i = 0; i < d->adapters.n; i++) {
        struct adapter_entry *old = &d->adapters.entries[i];
        struct adapter_entry *now;
        if (!old->name || old->error || !sched_find_adapter(d->sched, old->name))
            continue;
        now = (struct adapter_entry *)adapters_config_find(&next, old->name);
        if (now) {
            struct adapter_entry t = *now;
            *now = *old;
            *old = t;
        } else {
            struct adapter_entry *grown =
                realloc(next.entries, (next.n + 1) * sizeof *next.entries);
            if (!grown) {
                fprintf(stderr, "meshtuned: SIGHUP: out of memory keeping adapter %s\n",
                        old->name);
                continue;
            }
            next.entries = grown;
            next.entries[next.n++] = *old;
            memset(old, 0, sizeof *old); /* moved: adapters_config_free frees nothing of it */
        }
    }
    adapters_config_free(&d->adapters);
    d->adapters = next;
    for (size_t i = 0; i < d->adapters.n; i++) {
        struct adapter_entry *e = &d->adapters.entries[i];
        if (e->error)
            fprintf(stderr, "meshtuned: adapter %s: %s\n", e->name, e->error);
        else if (!sched_find_adapter(d->sched, e->name))
            adapter_start(d, e, 0);
    }
}

static void on_sighup(uv_signal_t *h, int signum)
{
    struct daemon *d = h->data;
    (void)signum;
    if (d->stopping)
        return;
    if (d->describing) {
        fprintf(stderr, "meshtuned: SIGHUP during start-up ignored: send it again once the "
                "daemon listens\n");
        return;
    }
    reload_adapters(d);
}

int main(int argc, char **argv)
{
    struct daemon d;
    char err[2048];
    struct sched_options so;
    size_t i;
    int rc, lock_fd;

    memset(&d, 0, sizeof(d));
    daemon_config_init(&d.cfg);
    rc = daemon_config_args(&d.cfg, argc, argv, err, sizeof err);
    if (rc == 1)
        return 0;
    if (rc < 0 || daemon_config_finish(&d.cfg, err, sizeof err) < 0) {
        fprintf(stderr, "meshtuned: %s\n", err);
        return 2;
    }
    if (adapters_config_load(&d.adapters, d.cfg.adapters_file, d.cfg.worker_dir, err,
                             sizeof err) != 0) {
        fprintf(stderr, "meshtuned: %s\n", err);
        return 2;
    }
    /* Before the store: a second daemon on this directory must not touch the database, resume
     * its jobs or write its meshes. The descriptor stays open (and locked) until exit. */
    if (state_lock_take(d.cfg.state_dir, &lock_fd, err, sizeof err) != 0) {
        fprintf(stderr, "meshtuned: %s\n", err);
        return 1;
    }
    if (store_open(d.cfg.database, &d.store, err, sizeof err) != 0) {
        fprintf(stderr, "meshtuned: %s\n", err);
        return 2;
    }
    d.loop = uv_default_loop();
    if ((rc = pool_init(&d.pool, d.loop, NULL)) < 0) {
        fprintf(stderr, "meshtuned: pool: %s\n", uv_strerror(rc));
        return 1;
    }
    memset(&so, 0, sizeof(so));
    so.state_dir = d.cfg.state_dir;
    so.max_queued = d.cfg.limits.max_queued_jobs;
    so.max_per_project = d.cfg.limits.max_jobs_per_project;
    if (sched_new(&d.sched, d.loop, &d.pool, d.store, &so, err, sizeof err) != 0) {
        fprintf(stderr, "meshtuned: %s\n", err);
        return 1;
    }
    /* Without its signal handlers the daemon could not be stopped cleanly: refuse to run. */
    if ((rc = uv_signal_init(d.loop, &d.sigterm)) < 0 ||
        (rc = uv_signal_init(d.loop, &d.sigint)) < 0 ||
        (rc = uv_signal_start(&d.sigterm, on_signal, SIGTERM)) < 0 ||
        (rc = uv_signal_start(&d.sigint, on_signal, SIGINT)) < 0) {
        fprintf(stderr, "meshtuned: signal handlers: %s\n", uv_strerror(rc));
        return 1;
    }
    d.sigterm.data = d.sigint.data = d.sighup.data = &d;
    if ((rc = uv_signal_init(d.loop, &d.sighup)) < 0 ||
        (rc = uv_signal_start(&d.sighup, on_sighup, SIGHUP)) < 0) {
        fprintf(stderr, "meshtuned: signal handlers: %s\n", uv_strerror(rc));
        return 1;
    }

    for (i = 0; i < d.adapters.n; i++) {
        struct adapter_entry *e = &d.adapters.entries[i];
        if (e->error)
            fprintf(stderr, "meshtuned: adapter %s: %s\n", e->name, e->error);
        else
            adapter_start(&d, e, 1);
    }
    if (d.describing == 0 && start_serving(&d) != 0) {
        d.exit_code = 1;
        shutdown_begin(&d);
    }
    uv_run(d.loop, UV_RUN_DEFAULT);
    /* Let every close callback run before the loop goes away. */
    uv_run(d.loop, UV_RUN_NOWAIT);
    if (d.server)
        server_free(d.server);
    methods_free(&d.methods);
    store_close(d.store);
    while (d.describes)
        describe_unlink(&d, d.describes);
    adapters_config_free(&d.adapters);
    daemon_config_free(&d.cfg);
    uv_loop_close(d.loop);
    close(lock_fd);
    fprintf(stderr, "meshtuned: stopped\n");
    return d.exit_code;
}
