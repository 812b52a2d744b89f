/* store.h: meshtuned's SQLite store — geometries by content hash, every evaluation with its raw
 * statistics (the clone cache), jobs with their spec, state, GA checkpoint and best mesh, and each
 * job's trajectory. Schema: sql/schema.sql. The store knows nothing of libuv, sockets or the GA's
 * internals (a checkpoint is opaque JSON to it); every call is synchronous.
 *
 * The daemon is the only process that opens the database. A struct store is one SQLite connection
 * with its statements prepared at open: use it from one thread at a time.
 *
 * Every function returns 0 or a negative STORE_E* code (below); those taking `char *err,
 * size_t errlen` write a message there a user can act on (err may be NULL). Ownership uses
 * jansson's words: "new reference" -> the caller json_decref()s it; "new buffer" -> the caller
 * free()s it.
 * Ids are > 0; an id argument of 0 means "none" where the documentation says so.
 */
#ifndef DAEMON_STORE_H
#define DAEMON_STORE_H

#include <errno.h>
#include <stddef.h>
#include <stdint.h>

#include <jansson.h>

#include "../mesh/metric.h"

/* Error codes: 0 or a negative errno value (libuv's convention), named where errno has no word
 * for it. */
enum {
    STORE_EINVAL = -EINVAL,     /* a bad argument (names the argument) */
    STORE_ENOMEM = -ENOMEM,
    STORE_ENOTFOUND = -ENOENT,  /* no such row */
    STORE_EDB = -EIO,           /* SQLite failed (the message carries SQLite's own) */
    STORE_EBUSY = -EBUSY,       /* another connection held the lock longer than the busy timeout */
    STORE_ECONFLICT = -EEXIST,  /* the write contradicts a row already stored */
    STORE_ETOOBIG = -EFBIG,     /* a value over STORE_VALUE_MAX */
    STORE_EFULL = -ENOSPC,      /* the disk, or the database's own page limit, is full */
    STORE_EVERSION = -4200,     /* the file was written by a newer meshtuned; it was left
                                   untouched */
    STORE_ECORRUPT = -4201      /* not a database, not meshtune's, or a value read back is
                                   malformed */
};

/* A static string describing a STORE_E* code (strerror() for any other errno value). */
const char *store_strerror(int code);

/* Hard ceilings, whatever the daemon's configured limits: no single value (blob or JSON text) is
 * written or read back above STORE_VALUE_MAX bytes, and no list call returns more than
 * STORE_LIST_MAX rows. Text fields (reasons, errors) are cut to STORE_TEXT_MAX bytes on a UTF-8
 * character boundary; names (project, adapter, mesher version, format) above STORE_NAME_MAX are
 * refused. */
#define STORE_VALUE_MAX (256u << 20)
#define STORE_LIST_MAX 10000
#define STORE_TEXT_MAX 4096
#define STORE_NAME_MAX 128

/* A name (project, adapter, version, format): 1..STORE_NAME_MAX bytes of UTF-8, no control
 * characters. Returns 0 or STORE_EINVAL naming `what`. Callers with a name from a request
 * check it first, so a client is told its field was wrong rather than of a store failure. */
int store_check_name(const char *name, const char *what, char *err, size_t errlen);

#define STORE_BUSY_TIMEOUT_MS 5000

struct store;

/* Opens (creating if missing) the database at `path` and brings its schema to the current
 * version. A file from a newer meshtuned is refused with STORE_EVERSION before anything is
 * written; a file that is not an SQLite database, or an SQLite database that is not meshtune's,
 * is refused with STORE_ECORRUPT, and the message names `path`. On success *out is a new store
 * (free with store_close). */
int store_open(const char *path, struct store **out, char *err, size_t errlen);
/* Finalizes the statements and closes the connection; NULL is a no-op. */
void store_close(struct store *s);
/* The WAL's checkpoints run on a thread of the store's own, never inside a commit
 * (daemon/store_wal.c). For tests: hold (1) or release (0) them, and the number run so far,
 * waiting up to timeout_ms for it to pass `after`. */
void store_wal_hold(struct store *s, int held);
uint64_t store_wal_checkpoints(struct store *s, uint64_t after, unsigned timeout_ms);
/* The schema version this build writes (PRAGMA user_version). */
int store_schema_version(void);

/* Groups several writes into one transaction (BEGIN IMMEDIATE ... COMMIT): while one is open,
 * the calls below join it instead of committing on their own, so e.g. a generation's job_evals
 * and its checkpoint become durable together. Groups nest (inner levels are savepoints), and
 * each call below is itself a savepoint inside an open group: a call that fails undoes only its
 * own writes, and the group may go on or be rolled back. Every begin needs one commit or one
 * rollback; only the outermost commit makes the writes durable. */
int store_tx_begin(struct store *s, char *err, size_t errlen);
int store_tx_commit(struct store *s, char *err, size_t errlen);
int store_tx_rollback(struct store *s);

/* ---- geometries ---- */

/* Stores `len` bytes of `content` under `hash` (64 lowercase hex digits: sha256 of content, which
 * the store checks). Idempotent: putting the same content again is a no-op; the same content under
 * another format is STORE_ECONFLICT. `content` is borrowed (copied). */
int store_geometry_put(struct store *s, const char *hash, const char *format, const void *content,
                       size_t len, char *err, size_t errlen);
/* The geometry `hash`: *content is a new buffer of *len bytes plus a terminating NUL (not
 * counted); `format` (may be NULL) receives the format name. The content's hash is checked
 * (STORE_ECORRUPT on mismatch). STORE_ENOTFOUND if absent. */
int store_geometry_get(struct store *s, const char *hash, char **content, size_t *len,
                       char format[STORE_NAME_MAX + 1], char *err, size_t errlen);

/* ---- evaluations (the clone cache) ---- */

enum store_eval_status { STORE_EVAL_OK = 0, STORE_EVAL_FAILED = 1 };

/* One cached evaluation, as read back. Release the owned members with store_eval_clear(). */
struct store_eval {
    int64_t id;
    enum store_eval_status status;
    char *reason;             /* FAILED: why (new buffer); OK: NULL */
    struct metric_stats stats; /* OK: the raw statistics; FAILED: zeroed */
    json_t *params;           /* the canonical parameter values (new reference) */
    double mesh_ms, score_ms; /* NAN when unknown */
    int64_t first_job;        /* the job that meshed it; 0 if none or since deleted */
    char mesh_sha256[65];     /* the mesh's identity (adapters/PROTOCOL.md); "" when unknown */
    char clone_key[65];
};
/* Frees reason, releases params and zeroes *e; safe on a zeroed or already cleared struct. */
void store_eval_clear(struct store_eval *e);

/* Looks up `clone_key` (64 hex digits, daemon/clone_key.h). 0 and *out filled (the caller
 * store_eval_clear()s it), STORE_ENOTFOUND (out zeroed), or another error. */
int store_eval_lookup(struct store *s, const char *clone_key, struct store_eval *out, char *err,
                      size_t errlen);

/* The evaluation `id`, as store_eval_lookup fills it. STORE_ENOTFOUND if there is none. */
int store_eval_get(struct store *s, int64_t id, struct store_eval *out, char *err,
                   size_t errlen);

/* Called for each row of store_eval_history; `e` is borrowed for the call. Returns 0 to go
 * on, or a negative code (with its own message) that stops the walk and is returned. */
typedef int store_eval_cb(const struct store_eval *e, void *data);
/* The newest `limit` (>= 1) evaluations of `geometry_hash` with `adapter` and
 * `mesher_version` whose id is below `before`, handed to cb in id order (oldest first): what
 * an optimizer learns from before its first generation. Returns 0, cb's code, or an error. */
int store_eval_history(struct store *s, const char *geometry_hash, const char *adapter,
                       const char *mesher_version, int64_t before, int limit,
                       store_eval_cb *cb, void *data, char *err, size_t errlen);

/* An evaluation to store. Everything is borrowed. */
struct store_eval_new {
    const char *clone_key;      /* NULL: clone_key() of the fields below; otherwise used as
                                   given (the caller may key on more than params) */
    const char *geometry_hash;  /* must be stored already */
    const char *adapter;
    const char *mesher_version;
    const json_t *params;       /* object name -> number, fixed + variable (all values) */
    enum store_eval_status status;
    const char *reason;         /* FAILED: required (cut to STORE_TEXT_MAX); OK: ignored */
    const struct metric_stats *stats; /* OK: required; FAILED: ignored */
    double mesh_ms, score_ms;   /* NAN or negative: unknown */
    int64_t first_job;          /* 0: none */
    const char *mesh_sha256;    /* 64 lowercase hex digits, or NULL: unknown */
    int replace_failure;        /* 1: a stored failure under the same key is replaced by this
                                   evaluation (in place: its id stays). For a failure the
                                   caller found to be an accident, not a fact (eval_cause.h). */
};
/* Stores *e unless its clone key is stored already (and, with replace_failure, holds a success),
 * and sets *id to the row that holds the key either way: the first writer wins, so two jobs
 * racing on one key both end with the same row (compare *id with what you expected if it
 * matters; STORE_ECONFLICT is never returned here). */
int store_eval_put(struct store *s, const struct store_eval_new *e, int64_t *id, char *err,
                   size_t errlen);

/* ---- jobs ---- */

/* A new job in state "queued". `spec` (borrowed) is the normalized job spec, stored as compact
 * JSON with sorted keys; the geometry must be stored already. Its history_before is one past
 * the newest evaluation, or, when an earlier job of the same geometry and adapter has the
 * identical spec, that job's (so the two learn from the same history). */
int store_job_create(struct store *s, const char *project, int priority, const json_t *spec,
                     const char *geometry_hash, const char *adapter, int64_t *id, char *err,
                     size_t errlen);
/* Sets state ("queued", "running", "done", "failed", "cancelled"), stop_reason and error
 * (NULL stores NULL; both cut to STORE_TEXT_MAX). The store does not police transitions.
 * STORE_ENOTFOUND if there is no such job. */
int store_job_set_state(struct store *s, int64_t id, const char *state, const char *stop_reason,
                        const char *error, char *err, size_t errlen);
/* Records the GA state after generation `generation` completed, with the best evaluation so far
 * (best_eval 0 and best_score NAN: none yet), in one transaction. `ga_state` is borrowed. */
int store_job_checkpoint(struct store *s, int64_t id, int generation, const json_t *ga_state,
                         int64_t best_eval, double best_score, char *err, size_t errlen);

/* The part of a checkpoint that grows with the job, its history entries (JSON objects, opaque
 * to the store: ga_history_json's), stored as rows of their own so that each checkpoint writes
 * what changed since the one before. Everything is borrowed. */
struct store_history {
    int64_t first;              /* the number of entries the job's checkpoint has now: the seq
                                 * of appended[0] */
    const json_t *appended;     /* array: the entries first, first + 1, ... (NULL: none) */
    const json_t *changed;      /* array: entries below `first` that changed (NULL: none) */
    const int64_t *changed_seq; /* their seqs, as many as `changed` has */
};
/* store_job_checkpoint with the entries new or changed since the job's last checkpoint, all in
 * the one transaction: the row then counts first + (appended) entries. A `first` other than the
 * count stored (a history that shrank, or a gap) is STORE_ECONFLICT and writes nothing, so
 * the entries stored are always exactly the checkpoint's. NULL `history`: the entries stay as
 * they are (what store_job_checkpoint does). */
int store_job_checkpoint_history(struct store *s, int64_t id, int generation,
                                 const json_t *ga_state, const struct store_history *history,
                                 int64_t best_eval, double best_score, char *err,
                                 size_t errlen);
/* Appends row `seq` (0, 1, ...) of the job's trajectory: candidate of `generation` evaluated as
 * `eval_id`, from the cache if `clone`, scoring `score` under the job's weights (NAN when the
 * evaluation failed). Adding the same (seq, eval_id) again is a no-op that keeps the first row
 * (a resumed job replaying a generation keeps its original clone flags); a different eval_id at
 * an existing seq is STORE_ECONFLICT. */
int store_job_eval_add(struct store *s, int64_t job_id, int64_t seq, int generation,
                       int64_t eval_id, int clone, double score, char *err, size_t errlen);
/* Whether the database accepts writes (again): rewrites job `id`'s row unchanged in a
 * transaction of its own. The scheduler calls it before resuming jobs it paused on a failed
 * write (a full disk). STORE_ENOTFOUND if there is no such job. */
int store_write_probe(struct store *s, int64_t job_id, char *err, size_t errlen);
/* The best mesh as MSH 4.1 (`len` bytes, borrowed, copied). */
int store_job_set_best_mesh(struct store *s, int64_t id, const void *msh, size_t len, char *err,
                            size_t errlen);
/* The best mesh copied from a stored mesh of evaluation `eval_id` (another job's best or default
 * mesh of it, else one with the same mesh hash on the same geometry): 0 when the job now has it,
 * STORE_ENOTFOUND when none is stored (or there is no such job). */
int store_job_reuse_best_mesh(struct store *s, int64_t id, int64_t eval_id, char *err,
                              size_t errlen);
/* The evaluation of the adapter's default parameters and its score under the job's weights, for
 * the "default vs optimized" comparison (score NAN if it failed). */
int store_job_set_default_eval(struct store *s, int64_t id, int64_t eval_id, double score,
                               char *err, size_t errlen);

/* Replaces the job's spec (borrowed): an area job records the jobs of its areas, which exist
 * only after it, and an area its boundary once its neighbours chose it (daemon/sched_area.c).
 * A job whose spec becomes that of an earlier job (same geometry and adapter) takes that
 * job's history_before, as job creation does, so it takes the same course. */
int store_job_set_spec(struct store *s, int64_t id, const json_t *spec, char *err,
                       size_t errlen);

/* How many evaluations of the history (history_before) the job's optimizer was told. */
int store_job_set_observed(struct store *s, int64_t id, int64_t observed, char *err,
                           size_t errlen);

/* The job as an object (new reference): id, project, state, priority, spec (object),
 * geometry_hash, adapter, checkpoint (object or null) and checkpoint_history (the array of its
 * stored history entries in seq order, empty for a checkpoint that holds its own, as those
 * written before schema version 6 do; STORE_ECORRUPT when one is missing), generation,
 * best_eval, best_score, default_eval, default_score, stop_reason, error, created, updated
 * (null where unset),
 * history_before (evaluations with a lower id are what it may learn from; null for a job from
 * before schema version 4), observed (how many of them its optimizer was told),
 * best_mesh_size (bytes, or null), counts of its trajectory: evaluations (rows), meshed
 * (clone 0), clones (clone 1: found in the store), failures (rows whose evaluation failed),
 * started and finished (when it first ran and when it ended; null until then) and ga_clones
 * (its GA's own repeats as of the last checkpoint, which have no trajectory row). */
int store_job_get(struct store *s, int64_t id, json_t **job, char *err, size_t errlen);
/* store_job_get without "checkpoint" (null): what the client methods read, at a fraction of the
 * cost (the GA state is most of a job row). */
int store_job_summary(struct store *s, int64_t id, json_t **job, char *err, size_t errlen);
/* The best mesh: *msh is a new buffer of *len bytes plus a NUL (not counted). STORE_ENOTFOUND if
 * there is no such job or it has no best mesh yet (the message says which). */
int store_job_best_mesh(struct store *s, int64_t id, char **msh, size_t *len, char *err,
                        size_t errlen);
/* pictures: the default mesh (MSH 4.1 of default_eval, `len` bytes, borrowed, copied), kept
 * for `meshtune compare`. Set only by the job that meshed it; reading falls back to the default
 * mesh another job stored for the same evaluation (the same clone key gives the same mesh), so
 * a job whose default came from the cache still has one. STORE_ENOTFOUND when neither exists.
 * *msh is a new buffer of *len bytes plus a NUL (not counted). */
int store_job_set_default_mesh(struct store *s, int64_t id, const void *msh, size_t len,
                               char *err, size_t errlen);
int store_job_default_mesh(struct store *s, int64_t id, char **msh, size_t *len, char *err,
                           size_t errlen);

/* How many rows this store's writes have changed since it was opened (it is the state
 * directory's only writer): equal counts, the same contents. */
uint64_t store_changes(const struct store *s);

/* Jobs as store_job_get describes them but without "checkpoint", oldest first; filtered by
 * project and/or state when not NULL. At most the STORE_LIST_MAX newest matches. *array is a new
 * reference. */
int store_job_list(struct store *s, const char *project, const char *state, json_t **array,
                   char *err, size_t errlen);
/* counts[i] = how many jobs are in states[i] (n of them), all of the store's, counted by one
 * query (store_count.c). */
int store_job_counts(struct store *s, const char *const *states, size_t n, int64_t *counts,
                     char *err, size_t errlen);
/* The job's trajectory in seq order (new reference): objects with seq, generation, eval_id,
 * clone (bool), score (or null), and the evaluation's clone_key, status ("ok"/"failed"), reason
 * (or null), params (object), stats (object, or null when failed), mesh_ms, score_ms.
 * STORE_ENOTFOUND if there is no such job. */
int store_job_evals(struct store *s, int64_t job_id, json_t **array, char *err, size_t errlen);

/* Evaluations of `geometry_hash` with `adapter` (NULL: every adapter) across all jobs and
 * projects, newest first, at most `limit` (1..STORE_LIST_MAX) (new reference): objects with id,
 * clone_key, adapter, mesher_version, params, status, reason, stats, mesh_ms, score_ms, created,
 * first_job and project (of the first job; null if none), jobs (the ids of the jobs whose
 * trajectories name it, ascending), and area ({"surface": tag, "name": name or null}) when the
 * first job was an area of an area job. `area` (NULL: all) keeps only the evaluations of the
 * area whose surface tag (in decimal) or name it is. */
int store_history_query(struct store *s, const char *geometry_hash, const char *adapter,
                        const char *area, int limit, json_t **array, char *err, size_t errlen);

/* Queued and running jobs, for resuming after a restart, by priority (highest first) then id
 * (new reference): each as store_job_get describes it plus "evals", its trajectory as
 * store_job_evals returns it. A job whose checkpoint history rows are missing or malformed
 * has "checkpoint_error" (why) instead of "checkpoint_history": that job cannot resume, the
 * others still do. */
int store_jobs_unfinished(struct store *s, json_t **array, char *err, size_t errlen);

#endif
