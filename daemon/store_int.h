/* store_int.h: the store's private layout, shared by its files only: store.c (the connection,
 * the schema versions, every SQL statement, transactions and the small helpers), store_row.c
 * (reading rows back without trusting them), store_eval.c (geometries, evaluations and the
 * history) and store_job.c (jobs and their trajectories). Nothing else includes it; the public
 * face is store.h. (The sched_int.h pattern.)
 */
#ifndef DAEMON_STORE_INT_H
#define DAEMON_STORE_INT_H

#include <stddef.h>
#include <stdint.h>

#include <jansson.h>
#include <sqlite3.h>

#include "store.h"

/* Every statement, prepared once at open. */
enum stmt_id {
    ST_BEGIN,
    ST_COMMIT,
    ST_ROLLBACK,
    ST_SAVEPOINT,
    ST_RELEASE,
    ST_ROLLBACK_TO,
    ST_GEOMETRY_PUT,
    ST_GEOMETRY_FORMAT,
    ST_GEOMETRY_GET,
    ST_EVAL_PUT,
    ST_EVAL_ID,
    ST_EVAL_REPLACE,
    ST_EVAL_LOOKUP,
    ST_EVAL_GET,
    ST_EVAL_HISTORY,
    ST_JOB_CREATE,
    ST_JOB_SET_STATE,
    ST_JOB_CHECKPOINT,
    ST_JOB_HISTORY_STORED,
    ST_JOB_HISTORY_ADD,
    ST_JOB_HISTORY_SET,
    ST_JOB_HISTORY,
    ST_JOB_EVAL_ADD,
    ST_JOB_EVAL_AT,
    ST_JOB_EVAL_COUNT,
    ST_JOB_SET_BEST_MESH,
    ST_JOB_SET_DEFAULT,
    ST_JOB_SET_OBSERVED,
    ST_JOB_SET_SPEC,
    ST_JOB_EXISTS,
    ST_JOB_TOUCH,
    ST_JOB_GET,
    ST_JOB_SUMMARY,
    ST_JOB_BEST_MESH,
    ST_JOB_REUSE_BEST_MESH,
    ST_JOB_SET_DEFAULT_MESH, /* pictures */
    ST_JOB_DEFAULT_MESH,
    ST_JOB_LIST,
    ST_JOB_EVALS,
    ST_HISTORY,
    ST_JOBS_UNFINISHED,
    ST_COUNT
};

/* The job columns every job listing reads (JOB_SELECT in store.c), in this order. */
enum job_col {
    JC_ID, JC_PROJECT, JC_STATE, JC_PRIORITY, JC_SPEC, JC_GEOMETRY, JC_ADAPTER, JC_CHECKPOINT,
    JC_GENERATION, JC_BEST_EVAL, JC_BEST_SCORE, JC_DEFAULT_EVAL, JC_DEFAULT_SCORE,
    JC_STOP_REASON, JC_ERROR, JC_CREATED, JC_UPDATED, JC_MESH_SIZE, JC_EVALS, JC_CLONES,
    JC_FAILURES, JC_HISTORY_BEFORE, JC_OBSERVED, JC_STARTED, JC_FINISHED, JC_GA_CLONES,
    JC_CHECKPOINT_HISTORY
};

struct store {
    sqlite3 *db;
    char *path;
    sqlite3_stmt *st[ST_COUNT];
    int tx_depth; /* 0: autocommit; 1: inside BEGIN IMMEDIATE; > 1: inside savepoints */
    struct store_wal *wal; /* the checkpoint thread (store_wal.c) */
};

/* ---- store_wal.c: WAL checkpoints off the loop's commits ---- */

/* Starts the checkpoint thread with its own connection and takes the loop connection's
 * automatic checkpoint over. Returns 0 or a STORE_E* code with err. */
int store_wal_start(struct store *s, char *err, size_t errlen);
/* Ends the thread (a checkpoint it runs is finished first) and closes its connection. */
void store_wal_stop(struct store *s);

/* ---- store.c: messages, checks, binding, stepping ---- */

/* Writes the message into err (may be NULL) and returns `code`. */
int store_fail(char *err, size_t errlen, int code, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
/* Maps an SQLite result to a STORE_E* code and writes "what: SQLite's message". */
int store_db_fail(struct store *s, int rc, char *err, size_t errlen, const char *what);
/* Resets a statement and clears its bindings: none stays active between calls. */
void store_reset(sqlite3_stmt *st);
/* A copy of free text fit for the database and for JSON (cut to STORE_TEXT_MAX bytes on a
 * character boundary, bytes that are not UTF-8 replaced by '?'). NULL stays NULL; *out is a
 * new buffer. Returns 0 or STORE_ENOMEM. */
int store_clean_text(const char *in, char **out);
/* 0 if `state` is one of the job states, else -1. */
int store_check_state(const char *state);
/* Compact JSON text of v (a new buffer), refused above STORE_VALUE_MAX. */
int store_dump_json(const json_t *v, size_t flags, char **out, const char *what, char *err,
                    size_t errlen);

/* A bind can fail (SQLITE_TOOBIG above the connection's length limit, SQLITE_NOMEM,
 * SQLITE_RANGE); the parameter is then left NULL and the statement would write another row
 * than the one asked for. So each bind below does nothing once *rc is not SQLITE_OK and
 * latches its own failure there, and store_bound() checks the latch once, before the step.
 * Text and blobs are bound SQLITE_STATIC: they must outlive the step. */
void store_bind_text(sqlite3_stmt *st, int *rc, int i, const char *text); /* NULL: NULL */
void store_bind_int(sqlite3_stmt *st, int *rc, int i, int v);
void store_bind_int64(sqlite3_stmt *st, int *rc, int i, int64_t v);
void store_bind_real(sqlite3_stmt *st, int *rc, int i, double v);  /* not finite: NULL */
void store_bind_id(sqlite3_stmt *st, int *rc, int i, int64_t id);  /* 0 ("none"): NULL */
void store_bind_blob(sqlite3_stmt *st, int *rc, int i, const void *p, size_t len);
/* 0 if every bind of `st` worked (rc is SQLITE_OK); otherwise resets st and returns the
 * error, the message naming `what`. */
int store_bound(struct store *s, sqlite3_stmt *st, int rc, char *err, size_t errlen,
                const char *what);
/* Steps a statement that returns no rows, and resets it. */
int store_exec(struct store *s, sqlite3_stmt *st, char *err, size_t errlen, const char *what);
/* Ends the transaction a call opened: commits if rc is 0, rolls back otherwise. */
int store_tx_end(struct store *s, int rc, char *err, size_t errlen);

/* ---- store_row.c: reading rows ----
 *
 * Nothing read back is trusted: sizes are checked against STORE_VALUE_MAX, JSON is parsed and
 * checked for its type, text must be UTF-8. The first failure is latched in struct store_row
 * so the builders can be chained and checked once. */

struct store_row {
    int rc;
    char *err;
    size_t errlen;
    const char *what; /* "job 7", "evaluation 12" */
};

void store_row_fail(struct store_row *r, int code, const char *fmt, const char *col);
/* Sets o[key] = v (stolen); latches STORE_ENOMEM when v is NULL. */
void store_row_put(struct store_row *r, json_t *o, const char *key, json_t *v);
json_t *store_col_int(sqlite3_stmt *st, int i);
json_t *store_col_real(sqlite3_stmt *st, int i);
json_t *store_col_text(struct store_row *r, sqlite3_stmt *st, int i, const char *name);
/* A JSON column: null for SQL NULL, else it must parse to an object. */
json_t *store_col_json(struct store_row *r, sqlite3_stmt *st, int i, const char *name);
/* A blob or text column copied into a new buffer with a NUL after it. */
int store_col_copy(sqlite3_stmt *st, int i, char **out, size_t *len);
/* One job row (enum job_col) as the object store_job_get documents. */
json_t *store_job_from_row(struct store_row *r, sqlite3_stmt *st, int with_checkpoint);
/* The evaluation columns of EVAL_COLUMNS (store.c), starting at column `base`, into o. */
void store_eval_fields(struct store_row *r, json_t *o, sqlite3_stmt *st, int base);
/* Steps `st` (bound, not yet stepped) to the end, appending build(st) for every row to a new
 * array. Resets st. */
int store_collect(struct store *s, sqlite3_stmt *st, struct store_row *r,
                  json_t *(*build)(struct store *, struct store_row *, sqlite3_stmt *),
                  json_t **array);

#endif
