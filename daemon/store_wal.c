/* store_wal.c: the store's WAL checkpoints, on a thread of their own (store_int.h).
 *
 * In WAL mode a commit appends to the -wal file and, with synchronous=NORMAL, syncs nothing;
 * the sync comes with the checkpoint that copies the WAL back into the database file. SQLite
 * runs that checkpoint inside the commit that takes the WAL past 1000 pages, so once every few
 * hundred evaluations one commit on the daemon's loop paid for copying the pages and for
 * fdatasync (2-15 ms, more on a busy disk) while a job waited for it. Here the commit only
 * notes the WAL's size (the WAL hook, which replaces SQLite's automatic checkpoint) and wakes
 * this thread, which checkpoints through a connection of its own (PASSIVE: it never waits for
 * the writer or a reader, and the writer never waits for it). The loop's connection is never
 * touched by this thread, so it keeps its one-thread rule (store.h). (Redis moves its fsync to
 * a background thread for the same reason.)
 *
 * On a crash nothing is lost that was not before: a committed transaction is in the -wal file,
 * which the next open replays into the database (the WAL is the durable copy; a checkpoint
 * only moves it). What changes is that the WAL may hold more than 1000 pages while this
 * thread is behind, which costs the next open a longer replay, never a commit.
 */
#include <pthread.h>
#include <stdio.h>
#include <unistd.h>
#include <stdlib.h>
#include <string.h>

#include <sqlite3.h>

#include "store_int.h"

/* SQLite's own threshold for its automatic checkpoint. */
#define WAL_CHECKPOINT_PAGES 1000

struct store_wal {
    pthread_t thread;
    pthread_mutex_t lock;
    pthread_cond_t wake;
    sqlite3 *db;       /* the thread's own connection */
    int wanted;        /* a commit took the WAL past the threshold */
    int stop;
    int held;          /* store_wal_hold: checkpoints wait (tests) */
    pid_t owner;       /* the process whose thread it is: a forked child has no such thread */
    uint64_t done;     /* checkpoints run */
};

static int on_commit(void *data, sqlite3 *db, const char *name, int pages)
{
    struct store_wal *w = data;
    (void)db;
    (void)name;
    if (pages >= WAL_CHECKPOINT_PAGES) {
        pthread_mutex_lock(&w->lock);
        w->wanted = 1;
        pthread_cond_signal(&w->wake);
        pthread_mutex_unlock(&w->lock);
    }
    return SQLITE_OK;
}

static void *wal_main(void *data)
{
    struct store_wal *w = data;
    pthread_mutex_lock(&w->lock);
    for (;;) {
        while (!w->stop && (!w->wanted || w->held))
            pthread_cond_wait(&w->wake, &w->lock);
        if (w->stop)
            break;
        w->wanted = 0;
        pthread_mutex_unlock(&w->lock);
        /* A checkpoint that cannot copy everything (a reader still needs old pages) copies
         * what it can; the next commit over the threshold asks again. */
        int rc = sqlite3_wal_checkpoint_v2(w->db, NULL, SQLITE_CHECKPOINT_PASSIVE, NULL, NULL);
        if (rc != SQLITE_OK && rc != SQLITE_BUSY)
            fprintf(stderr, "meshtuned: WAL checkpoint: %s\n", sqlite3_errmsg(w->db));
        pthread_mutex_lock(&w->lock);
        w->done++;
        pthread_cond_broadcast(&w->wake);
    }
    pthread_mutex_unlock(&w->lock);
    return NULL;
}

int store_wal_start(struct store *s, char *err, size_t errlen)
{
    struct store_wal *w = calloc(1, sizeof *w);
    if (!w)
        return store_fail(err, errlen, STORE_ENOMEM, "%s: out of memory", s->path);
    int rc = sqlite3_open_v2(s->path, &w->db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_NOMUTEX, NULL);
    if (rc != SQLITE_OK) {
        rc = store_fail(err, errlen, STORE_EDB, "%s: cannot open the checkpoint connection: %s",
                        s->path, w->db ? sqlite3_errmsg(w->db) : sqlite3_errstr(rc));
        sqlite3_close(w->db);
        free(w);
        return rc;
    }
    sqlite3_busy_timeout(w->db, STORE_BUSY_TIMEOUT_MS);
    sqlite3_db_config(w->db, SQLITE_DBCONFIG_DEFENSIVE, 1, NULL);
    sqlite3_db_config(w->db, SQLITE_DBCONFIG_TRUSTED_SCHEMA, 0, NULL);
    /* A connection knows the file is in WAL mode once it has read it; until then a checkpoint
     * through it does nothing. */
    rc = sqlite3_exec(w->db, "PRAGMA schema_version", NULL, NULL, NULL);
    if (rc != SQLITE_OK) {
        rc = store_fail(err, errlen, STORE_EDB, "%s: the checkpoint connection cannot read: %s",
                        s->path, sqlite3_errmsg(w->db));
        sqlite3_close(w->db);
        free(w);
        return rc;
    }
    pthread_mutex_init(&w->lock, NULL);
    pthread_cond_init(&w->wake, NULL);
    if (pthread_create(&w->thread, NULL, wal_main, w) != 0) {
        pthread_cond_destroy(&w->wake);
        pthread_mutex_destroy(&w->lock);
        sqlite3_close(w->db);
        free(w);
        return store_fail(err, errlen, STORE_ENOMEM, "%s: cannot start the checkpoint thread",
                          s->path);
    }
    w->owner = getpid();
    s->wal = w;
    /* Replaces the automatic checkpoint (sqlite3_wal_autocheckpoint is this hook). */
    sqlite3_wal_hook(s->db, on_commit, w);
    return 0;
}

void store_wal_stop(struct store *s)
{
    struct store_wal *w = s->wal;
    if (!w)
        return;
    sqlite3_wal_hook(s->db, NULL, NULL);
    s->wal = NULL;
    if (w->owner != getpid())
        return; /* a forked child's copy: its thread, lock and condition are the parent's */
    pthread_mutex_lock(&w->lock);
    w->stop = 1;
    pthread_cond_signal(&w->wake);
    pthread_mutex_unlock(&w->lock);
    pthread_join(w->thread, NULL);
    pthread_cond_destroy(&w->wake);
    pthread_mutex_destroy(&w->lock);
    sqlite3_close(w->db);
    free(w);
}

void store_wal_hold(struct store *s, int held)
{
    struct store_wal *w = s->wal;
    if (!w)
        return;
    pthread_mutex_lock(&w->lock);
    w->held = held;
    pthread_cond_signal(&w->wake);
    pthread_mutex_unlock(&w->lock);
}

uint64_t store_wal_checkpoints(struct store *s, uint64_t after, unsigned timeout_ms)
{
    struct store_wal *w = s->wal;
    if (!w)
        return 0;
    struct timespec until;
    clock_gettime(CLOCK_REALTIME, &until);
    until.tv_sec += timeout_ms / 1000;
    until.tv_nsec += (long)(timeout_ms % 1000) * 1000000L;
    if (until.tv_nsec >= 1000000000L) {
        until.tv_sec++;
        until.tv_nsec -= 1000000000L;
    }
    pthread_mutex_lock(&w->lock);
    while (w->done <= after && pthread_cond_timedwait(&w->wake, &w->lock, &until) == 0)
        ;
    uint64_t done = w->done;
    pthread_mutex_unlock(&w->lock);
    return done;
}
