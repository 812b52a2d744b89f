/* store_job.c: jobs — their spec, state, checkpoint, best and default meshes — and each job's
 * trajectory (store.h). The SQL is store.c's; rows are read back through store_row.c. What a
 * state or a checkpoint means is the scheduler's business.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <sqlite3.h>

#include "../util/sha256.h"
#include "store_int.h"

/* ---- jobs ---- */

int store_job_create(struct store *s, const char *project, int priority, const json_t *spec,
                     const char *geometry_hash, const char *adapter, int64_t *id, char *err,
                     size_t errlen)
{
    sqlite3_stmt *st = s->st[ST_JOB_CREATE];
    int b = SQLITE_OK;
    char *text = NULL;
    int rc;

    *id = 0;
    if ((rc = store_check_name(project, "project", err, errlen)) < 0 ||
        (rc = store_check_name(adapter, "adapter", err, errlen)) < 0)
        return rc;
    if (!sha256_is_hex(geometry_hash))
        return store_fail(err, errlen, STORE_EINVAL, "job: geometry hash: expected 64 hex digits");
    if (!json_is_object(spec))
        return store_fail(err, errlen, STORE_EINVAL, "job spec: expected an object");
    if ((rc = store_dump_json(spec, JSON_SORT_KEYS, &text, "job spec", err, errlen)) < 0)
        return rc;
    if ((rc = store_tx_begin(s, err, errlen)) < 0)
        goto out;
    store_bind_text(st, &b, 1, project);
    store_bind_int(st, &b, 2, priority);
    store_bind_text(st, &b, 3, text);
    store_bind_text(st, &b, 4, geometry_hash);
    store_bind_text(st, &b, 5, adapter);
    rc = b == SQLITE_OK ? sqlite3_step(st) : b;
    store_reset(st);
    if (rc == SQLITE_CONSTRAINT_FOREIGNKEY)
        rc = store_fail(err, errlen, STORE_ENOTFOUND, "job: geometry %.12s is not stored",
                        geometry_hash);
    else if (rc != SQLITE_DONE)
        rc = store_db_fail(s, rc, err, errlen, "create job");
    else
        rc = 0, *id = sqlite3_last_insert_rowid(s->db);
    rc = store_tx_end(s, rc, err, errlen);
    if (rc < 0)
        *id = 0;
out:
    free(text);
    return rc;
}

/* Runs a bound UPDATE of one job in its own transaction; STORE_ENOTFOUND if no row changed. */
static int update_job(struct store *s, sqlite3_stmt *st, int b, int64_t id,
                      const char *what, char *err, size_t errlen)
{
    int rc = store_bound(s, st, b, err, errlen, what);
    if (rc < 0)
        return rc;
    rc = store_tx_begin(s, err, errlen);
    if (rc < 0) {
        store_reset(st);
        return rc;
    }
    rc = sqlite3_step(st);
    store_reset(st);
    if (rc == SQLITE_CONSTRAINT_FOREIGNKEY)
        rc = store_fail(err, errlen, STORE_ENOTFOUND, "%s: job %lld: the evaluation does not exist",
                        what, (long long)id);
    else if (rc != SQLITE_DONE)
        rc = store_db_fail(s, rc, err, errlen, what);
    else if (sqlite3_changes(s->db) == 0)
        rc = store_fail(err, errlen, STORE_ENOTFOUND, "%s: job %lld: no such job", what,
                        (long long)id);
    else
        rc = 0;
    return store_tx_end(s, rc, err, errlen);
}

int store_job_set_state(struct store *s, int64_t id, const char *state, const char *stop_reason,
                        const char *error, char *err, size_t errlen)
{
    sqlite3_stmt *st = s->st[ST_JOB_SET_STATE];
    int b = SQLITE_OK;
    char *reason = NULL, *message = NULL;
    int rc;

    if (store_check_state(state) < 0)
        return store_fail(err, errlen, STORE_EINVAL,
                          "job state: '%s' is not queued, running, done, failed or cancelled",
                          state ? state : "(null)");
    if (store_clean_text(stop_reason, &reason) < 0 || store_clean_text(error, &message) < 0) {
        rc = store_fail(err, errlen, STORE_ENOMEM, "job %lld: out of memory", (long long)id);
        goto out;
    }
    store_bind_int64(st, &b, 1, id);
    store_bind_text(st, &b, 2, state);
    store_bind_text(st, &b, 3, reason);
    store_bind_text(st, &b, 4, message);
    rc = update_job(s, st, b, id, "set job state", err, errlen);
out:
    free(reason);
    free(message);
    return rc;
}

/* Entry `seq` of job id's checkpoint history written with statement `which` (add or set);
 * `changed` is set to whether a row was written. */
static int history_put(struct store *s, int which, int64_t id, int64_t seq, const json_t *entry,
                       int *changed, char *err, size_t errlen)
{
    sqlite3_stmt *st = s->st[which];
    char what[64], *text = NULL;
    int b = SQLITE_OK, rc;

    snprintf(what, sizeof what, "checkpoint: job %lld: history entry %lld", (long long)id,
             (long long)seq);
    if (!json_is_object(entry))
        return store_fail(err, errlen, STORE_EINVAL, "%s: not an object", what);
    if ((rc = store_dump_json(entry, 0, &text, what, err, errlen)) < 0)
        return rc;
    store_bind_int64(st, &b, 1, id);
    store_bind_int64(st, &b, 2, seq);
    store_bind_text(st, &b, 3, text);
    rc = b == SQLITE_OK ? sqlite3_step(st) : b;
    store_reset(st);
    free(text);
    if ((rc & 0xff) == SQLITE_CONSTRAINT)
        return store_fail(err, errlen, STORE_ECONFLICT, "%s: stored already", what);
    if (rc != SQLITE_DONE)
        return store_db_fail(s, rc, err, errlen, what);
    *changed = sqlite3_changes(s->db) > 0;
    return 0;
}

/* Writes h's entries in the open transaction after checking them against the `stored`
 * entries the job's checkpoint has; *total is the count after. */
static int history_write(struct store *s, int64_t id, int64_t stored,
                         const struct store_history *h, int64_t *total, char *err,
                         size_t errlen)
{
    size_t n = h ? json_array_size(h->appended) : 0, nc = h ? json_array_size(h->changed) : 0;
    int64_t first = h ? h->first : stored;
    int changed, rc;

    if (first < stored)
        return store_fail(err, errlen, STORE_ECONFLICT, "checkpoint: job %lld: the history "
                          "shrank: %lld entries are stored, the new ones start at %lld",
                          (long long)id, (long long)stored, (long long)first);
    if (first > stored)
        return store_fail(err, errlen, STORE_ECONFLICT, "checkpoint: job %lld: a gap in the "
                          "history: %lld entries are stored, the new ones start at %lld",
                          (long long)id, (long long)stored, (long long)first);
    if (nc && !h->changed_seq)
        return store_fail(err, errlen, STORE_EINVAL, "checkpoint: changed entries without "
                          "their seqs");
    for (size_t k = 0; k < nc; k++) {
        if (h->changed_seq[k] < 0 || h->changed_seq[k] >= first)
            return store_fail(err, errlen, STORE_EINVAL, "checkpoint: job %lld: changed entry "
                              "%lld is not one of the %lld stored", (long long)id,
                              (long long)h->changed_seq[k], (long long)first);
        if ((rc = history_put(s, ST_JOB_HISTORY_SET, id, h->changed_seq[k],
                              json_array_get(h->changed, k), &changed, err, errlen)) < 0)
            return rc;
        if (!changed)
            return store_fail(err, errlen, STORE_ECORRUPT, "checkpoint: job %lld: history "
                              "entry %lld is counted but not stored", (long long)id,
                              (long long)h->changed_seq[k]);
    }
    for (size_t k = 0; k < n; k++)
        if ((rc = history_put(s, ST_JOB_HISTORY_ADD, id, first + (int64_t)k,
                              json_array_get(h->appended, k), &changed, err, errlen)) < 0)
            return rc;
    *total = first + (int64_t)n;
    return 0;
}

int store_job_checkpoint_history(struct store *s, int64_t id, int generation,
                                 const json_t *ga_state, const struct store_history *history,
                                 int64_t best_eval, double best_score, char *err,
                                 size_t errlen)
{
    sqlite3_stmt *st = s->st[ST_JOB_CHECKPOINT];
    int b = SQLITE_OK;
    char *text = NULL;
    int64_t stored = 0, total = 0;
    int rc;

    if (generation < 0)
        return store_fail(err, errlen, STORE_EINVAL, "checkpoint: negative generation %d",
                          generation);
    if (!json_is_object(ga_state))
        return store_fail(err, errlen, STORE_EINVAL, "checkpoint: the GA state is not an object");
    if (history && ((history->appended && !json_is_array(history->appended)) ||
                    (history->changed && !json_is_array(history->changed))))
        return store_fail(err, errlen, STORE_EINVAL, "checkpoint: history entries must be "
                          "arrays");
    /* Key order kept as written (no JSON_SORT_KEYS): the state is the GA's, verbatim. jansson
     * prints reals with 17 significant digits, so every double comes back bit for bit. */
    if ((rc = store_dump_json(ga_state, 0, &text, "checkpoint", err, errlen)) < 0)
        return rc;
    if ((rc = store_tx_begin(s, err, errlen)) < 0)
        goto out;
    /* The entries stored, as the job row counts them, decide where the new ones go. */
    sqlite3_stmt *q = s->st[ST_JOB_HISTORY_STORED];
    store_bind_int64(q, &b, 1, id);
    rc = b == SQLITE_OK ? sqlite3_step(q) : b;
    if (rc == SQLITE_ROW)
        stored = sqlite3_column_int64(q, 0), rc = 0;
    else if (rc == SQLITE_DONE)
        rc = store_fail(err, errlen, STORE_ENOTFOUND, "checkpoint: job %lld: no such job",
                        (long long)id);
    else
        rc = store_db_fail(s, rc, err, errlen, "checkpoint");
    store_reset(q);
    if (rc == 0)
        rc = history_write(s, id, stored, history, &total, err, errlen);
    if (rc == 0) {
        store_bind_int64(st, &b, 1, id);
        store_bind_text(st, &b, 2, text);
        store_bind_int(st, &b, 3, generation);
        store_bind_id(st, &b, 4, best_eval);
        store_bind_real(st, &b, 5, best_score);
        store_bind_int64(st, &b, 6, total);
        rc = update_job(s, st, b, id, "checkpoint", err, errlen);
    }
    rc = store_tx_end(s, rc, err, errlen);
out:
    free(text);
    return rc;
}

int store_job_checkpoint(struct store *s, int64_t id, int generation, const json_t *ga_state,
                         int64_t best_eval, double best_score, char *err, size_t errlen)
{
    return store_job_checkpoint_history(s, id, generation, ga_state, NULL, best_eval,
                                        best_score, err, errlen);
}

int store_job_eval_add(struct store *s, int64_t job_id, int64_t seq, int generation,
                       int64_t eval_id, int clone, double score, char *err, size_t errlen)
{
    sqlite3_stmt *st = s->st[ST_JOB_EVAL_ADD];
    int b = SQLITE_OK;
    int rc;

    if (seq < 0 || generation < 0 || eval_id <= 0)
        return store_fail(err, errlen, STORE_EINVAL,
                          "job %lld trajectory: seq %lld, generation %d, evaluation %lld out "
                          "of range",
                          (long long)job_id, (long long)seq, generation, (long long)eval_id);
    if ((rc = store_tx_begin(s, err, errlen)) < 0)
        return rc;
    store_bind_int64(st, &b, 1, job_id);
    store_bind_int64(st, &b, 2, seq);
    store_bind_int(st, &b, 3, generation);
    store_bind_int64(st, &b, 4, eval_id);
    store_bind_int(st, &b, 5, clone ? 1 : 0);
    store_bind_real(st, &b, 6, score);
    rc = b == SQLITE_OK ? sqlite3_step(st) : b;
    store_reset(st);
    if (rc == SQLITE_CONSTRAINT_FOREIGNKEY)
        rc = store_fail(err, errlen, STORE_ENOTFOUND,
                        "job %lld trajectory: the job or evaluation %lld does not exist",
                        (long long)job_id, (long long)eval_id);
    else if (rc != SQLITE_DONE)
        rc = store_db_fail(s, rc, err, errlen, "add to job trajectory");
    else
        rc = 0;
    if (rc == 0 && sqlite3_changes(s->db) == 1) {
        /* A new row: the job's counts move with it, in the same transaction. */
        st = s->st[ST_JOB_EVAL_COUNT];
        store_bind_int64(st, &b, 1, job_id);
        store_bind_int(st, &b, 2, clone ? 1 : 0);
        store_bind_int64(st, &b, 3, eval_id);
        rc = store_bound(s, st, b, err, errlen, "count job trajectory");
        if (rc == 0)
            rc = store_exec(s, st, err, errlen, "count job trajectory");
    } else if (rc == 0) {
        st = s->st[ST_JOB_EVAL_AT];
        store_bind_int64(st, &b, 1, job_id);
        store_bind_int64(st, &b, 2, seq);
        rc = b == SQLITE_OK ? sqlite3_step(st) : b;
        if (rc == SQLITE_ROW)
            rc = sqlite3_column_int64(st, 0) == eval_id
                     ? 0
                     : store_fail(err, errlen, STORE_ECONFLICT,
                                  "job %lld trajectory: seq %lld is evaluation %lld already, "
                                  "not %lld",
                                  (long long)job_id, (long long)seq,
                                  (long long)sqlite3_column_int64(st, 0), (long long)eval_id);
        else
            rc = store_db_fail(s, rc, err, errlen, "add to job trajectory");
        store_reset(st);
    }
    return store_tx_end(s, rc, err, errlen);
}

int store_job_set_best_mesh(struct store *s, int64_t id, const void *msh, size_t len, char *err,
                            size_t errlen)
{
    sqlite3_stmt *st = s->st[ST_JOB_SET_BEST_MESH];
    int b = SQLITE_OK;
    if (!msh || len == 0)
        return store_fail(err, errlen, STORE_EINVAL, "job %lld: empty best mesh", (long long)id);
    if (len > STORE_VALUE_MAX)
        return store_fail(err, errlen, STORE_ETOOBIG,
                          "job %lld: best mesh of %zu bytes, at most %u",
                          (long long)id, len, STORE_VALUE_MAX);
    store_bind_int64(st, &b, 1, id);
    store_bind_blob(st, &b, 2, msh, len);
    return update_job(s, st, b, id, "set best mesh", err, errlen);
}

int store_job_reuse_best_mesh(struct store *s, int64_t id, int64_t eval_id, char *err,
                              size_t errlen)
{
    sqlite3_stmt *st = s->st[ST_JOB_REUSE_BEST_MESH];
    int b = SQLITE_OK;
    store_bind_int64(st, &b, 1, id);
    store_bind_int64(st, &b, 2, eval_id);
    /* update_job's "no such job" is also "no mesh of it stored": the row is left alone. */
    return update_job(s, st, b, id, "reuse a stored best mesh", err, errlen);
}

int store_job_set_observed(struct store *s, int64_t id, int64_t observed, char *err,
                          size_t errlen)
{
    sqlite3_stmt *st = s->st[ST_JOB_SET_OBSERVED];
    int b = SQLITE_OK;
    if (observed < 0)
        return store_fail(err, errlen, STORE_EINVAL, "job %lld: observed %lld is negative",
                          (long long)id, (long long)observed);
    store_bind_int64(st, &b, 1, id);
    store_bind_int64(st, &b, 2, observed);
    return update_job(s, st, b, id, "set observed", err, errlen);
}

int store_job_set_spec(struct store *s, int64_t id, const json_t *spec, char *err,
                       size_t errlen)
{
    sqlite3_stmt *st = s->st[ST_JOB_SET_SPEC];
    int b = SQLITE_OK, rc;
    char *text = NULL;
    if (!json_is_object(spec))
        return store_fail(err, errlen, STORE_EINVAL, "job spec: expected an object");
    if ((rc = store_dump_json(spec, JSON_SORT_KEYS, &text, "job spec", err, errlen)) < 0)
        return rc;
    store_bind_int64(st, &b, 1, id);
    store_bind_text(st, &b, 2, text);
    rc = update_job(s, st, b, id, "set spec", err, errlen);
    free(text);
    return rc;
}

int store_job_set_default_eval(struct store *s, int64_t id, int64_t eval_id, double score,
                               char *err, size_t errlen)
{
    sqlite3_stmt *st = s->st[ST_JOB_SET_DEFAULT];
    int b = SQLITE_OK;
    if (eval_id <= 0)
        return store_fail(err, errlen, STORE_EINVAL, "job %lld: default evaluation id %lld",
                          (long long)id, (long long)eval_id);
    store_bind_int64(st, &b, 1, id);
    store_bind_int64(st, &b, 2, eval_id);
    store_bind_real(st, &b, 3, score);
    return update_job(s, st, b, id, "set default evaluation", err, errlen);
}

int store_write_probe(struct store *s, int64_t job_id, char *err, size_t errlen)
{
    sqlite3_stmt *st = s->st[ST_JOB_TOUCH];
    int b = SQLITE_OK;
    store_bind_int64(st, &b, 1, job_id);
    return update_job(s, st, b, job_id, "write probe", err, errlen);
}

static json_t *build_job(struct store *s, struct store_row *r, sqlite3_stmt *st)
{
    (void)s;
    return store_job_from_row(r, st, 0);
}

/* The checkpoint's history entries of a job read with its checkpoint, into job as
 * "checkpoint_history": exactly the `count` rows seq 0 .. count-1, each a JSON object, or
 * STORE_ECORRUPT naming what is missing. Runs while the job's own query may still be
 * stepping (one connection: the same snapshot). */
static int checkpoint_history(struct store *s, int64_t id, int64_t count, json_t *job,
                              struct store_row *r)
{
    sqlite3_stmt *st = s->st[ST_JOB_HISTORY];
    json_t *arr = json_array();
    int64_t next = 0;
    int b = SQLITE_OK, rc;

    if (!arr)
        return r->rc = store_fail(r->err, r->errlen, STORE_ENOMEM, "%s: out of memory",
                                  r->what);
    store_bind_int64(st, &b, 1, id);
    if (b != SQLITE_OK) {
        json_decref(arr);
        return r->rc = store_bound(s, st, b, r->err, r->errlen, r->what);
    }
    while ((rc = sqlite3_step(st)) == SQLITE_ROW && r->rc == 0) {
        int64_t seq = sqlite3_column_int64(st, 0);
        if (seq != next || next >= count) {
            store_fail(r->err, r->errlen, STORE_ECORRUPT, "%s: checkpoint history: entry %lld "
                       "where %lld of %lld was due", r->what, (long long)seq, (long long)next,
                       (long long)count);
            r->rc = STORE_ECORRUPT;
            break;
        }
        json_t *e = store_col_json(r, st, 1, "checkpoint history entry");
        if (e && json_array_append_new(arr, e) < 0)
            store_row_fail(r, STORE_ENOMEM, "%s: out of memory", "checkpoint history");
        next++;
    }
    if (r->rc == 0 && rc != SQLITE_ROW && rc != SQLITE_DONE)
        r->rc = store_db_fail(s, rc, r->err, r->errlen, r->what);
    store_reset(st);
    if (r->rc == 0 && next != count) {
        store_fail(r->err, r->errlen, STORE_ECORRUPT, "%s: checkpoint history: %lld of its %lld "
                   "entries are stored", r->what, (long long)next, (long long)count);
        r->rc = STORE_ECORRUPT;
    }
    if (r->rc) {
        json_decref(arr);
        return r->rc;
    }
    store_row_put(r, job, "checkpoint_history", arr);
    return r->rc;
}

/* A job row read with its checkpoint: the object with "checkpoint_history" too. `lenient`:
 * history rows missing or malformed (STORE_ECORRUPT) are that job's "checkpoint_error" (the
 * message) instead of an error of the whole read, so that a resume fails that job alone. */
static json_t *job_with_checkpoint(struct store *s, struct store_row *r, sqlite3_stmt *st,
                                   int lenient)
{
    json_t *job = store_job_from_row(r, st, 1);
    char msg[256] = "", what[40];
    struct store_row hr = {0, msg, sizeof msg, what};
    snprintf(what, sizeof what, "job %lld", (long long)sqlite3_column_int64(st, JC_ID));
    if (!job || checkpoint_history(s, sqlite3_column_int64(st, JC_ID),
                                   sqlite3_column_int64(st, JC_CHECKPOINT_HISTORY), job,
                                   &hr) == 0)
        return job;
    if (lenient && hr.rc == STORE_ECORRUPT) {
        store_row_put(r, job, "checkpoint_error", json_string(msg));
        if (r->rc == 0)
            return job;
    } else {
        r->rc = store_fail(r->err, r->errlen, hr.rc, "%s", msg);
    }
    json_decref(job);
    return NULL;
}

static int job_get(struct store *s, int64_t id, int with_checkpoint, json_t **job, char *err,
                   size_t errlen)
{
    sqlite3_stmt *st = s->st[with_checkpoint ? ST_JOB_GET : ST_JOB_SUMMARY];
    int b = SQLITE_OK;
    char what[40];
    struct store_row r;
    int rc;

    *job = NULL;
    snprintf(what, sizeof(what), "job %lld", (long long)id);
    r = (struct store_row){0, err, errlen, what};
    store_bind_int64(st, &b, 1, id);
    rc = b == SQLITE_OK ? sqlite3_step(st) : b;
    if (rc == SQLITE_ROW)
        *job = with_checkpoint ? job_with_checkpoint(s, &r, st, 0)
                               : store_job_from_row(&r, st, 0),
        rc = r.rc;
    else if (rc == SQLITE_DONE)
        rc = store_fail(err, errlen, STORE_ENOTFOUND, "%s: no such job", what);
    else
        rc = store_db_fail(s, rc, err, errlen, what);
    store_reset(st);
    return rc;
}

int store_job_get(struct store *s, int64_t id, json_t **job, char *err, size_t errlen)
{
    return job_get(s, id, 1, job, err, errlen);
}

int store_job_summary(struct store *s, int64_t id, json_t **job, char *err, size_t errlen)
{
    return job_get(s, id, 0, job, err, errlen);
}

/* A job's mesh blob from statement `which` (best or default; `what` names it in messages). */
static int job_mesh(struct store *s, int which, const char *what, int64_t id, char **msh,
                    size_t *len, char *err, size_t errlen)
{
    sqlite3_stmt *st = s->st[which];
    int b = SQLITE_OK;
    int rc;

    *msh = NULL;
    *len = 0;
    store_bind_int64(st, &b, 1, id);
    rc = b == SQLITE_OK ? sqlite3_step(st) : b;
    if (rc == SQLITE_DONE)
        rc = store_fail(err, errlen, STORE_ENOTFOUND, "job %lld: no such job", (long long)id);
    else if (rc != SQLITE_ROW)
        rc = store_db_fail(s, rc, err, errlen, which == ST_JOB_BEST_MESH ? "read best mesh"
                                                                    : "read default mesh");
    else if (sqlite3_column_type(st, 0) == SQLITE_NULL)
        rc = store_fail(err, errlen, STORE_ENOTFOUND, "job %lld: no %s mesh %s", (long long)id,
                        what,
                        which == ST_JOB_BEST_MESH ? "yet" : "stored");
    else if ((rc = store_col_copy(st, 0, msh, len)) < 0)
        store_fail(err, errlen, rc, "job %lld: cannot read the %s mesh (%s)", (long long)id, what,
                   store_strerror(rc));
    store_reset(st);
    return rc;
}

int store_job_best_mesh(struct store *s, int64_t id, char **msh, size_t *len, char *err,
                        size_t errlen)
{
    return job_mesh(s, ST_JOB_BEST_MESH, "best", id, msh, len, err, errlen);
}

/* ---- pictures: the default mesh ---- */

int store_job_set_default_mesh(struct store *s, int64_t id, const void *msh, size_t len,
                               char *err, size_t errlen)
{
    sqlite3_stmt *st = s->st[ST_JOB_SET_DEFAULT_MESH];
    int b = SQLITE_OK;
    if (!msh || len == 0)
        return store_fail(err, errlen, STORE_EINVAL, "job %lld: empty default mesh", (long long)id);
    if (len > STORE_VALUE_MAX)
        return store_fail(err, errlen, STORE_ETOOBIG,
                          "job %lld: default mesh of %zu bytes, at most %u",
                          (long long)id, len, STORE_VALUE_MAX);
    store_bind_int64(st, &b, 1, id);
    store_bind_blob(st, &b, 2, msh, len);
    return update_job(s, st, b, id, "set default mesh", err, errlen);
}

int store_job_default_mesh(struct store *s, int64_t id, char **msh, size_t *len, char *err,
                           size_t errlen)
{
    return job_mesh(s, ST_JOB_DEFAULT_MESH, "default", id, msh, len, err, errlen);
}

uint64_t store_changes(const struct store *s)
{
    return (uint64_t)sqlite3_total_changes64(s->db);
}

int store_job_list(struct store *s, const char *project, const char *state, json_t **array,
                   char *err, size_t errlen)
{
    sqlite3_stmt *st = s->st[ST_JOB_LIST];
    int b = SQLITE_OK;
    struct store_row r = {0, err, errlen, "job list"};
    int rc;

    *array = NULL;
    if (project && (rc = store_check_name(project, "project", err, errlen)) < 0)
        return rc;
    if (state && store_check_state(state) < 0)
        return store_fail(err, errlen, STORE_EINVAL,
                          "job state: '%s' is not queued, running, done, failed or cancelled",
                          state);
    store_bind_text(st, &b, 1, project);
    store_bind_text(st, &b, 2, state);
    store_bind_int(st, &b, 3, STORE_LIST_MAX);
    if ((rc = store_bound(s, st, b, err, errlen, "job list")) < 0)
        return rc;
    return store_collect(s, st, &r, build_job, array);
}

static json_t *build_job_eval(struct store *s, struct store_row *r, sqlite3_stmt *st)
{
    json_t *o = json_object();
    (void)s;
    if (!o) {
        store_row_fail(r, STORE_ENOMEM, "%s: out of memory", "trajectory");
        return NULL;
    }
    store_row_put(r, o, "seq", store_col_int(st, 0));
    store_row_put(r, o, "generation", store_col_int(st, 1));
    store_row_put(r, o, "eval_id", store_col_int(st, 2));
    store_row_put(r, o, "clone", json_boolean(sqlite3_column_int(st, 3) != 0));
    store_row_put(r, o, "score", store_col_real(st, 4));
    store_eval_fields(r, o, st, 5);
    if (r->rc) {
        json_decref(o);
        return NULL;
    }
    return o;
}

/* The trajectory of a job known to exist. */
static int job_evals(struct store *s, int64_t job_id, json_t **array, char *err, size_t errlen)
{
    sqlite3_stmt *st = s->st[ST_JOB_EVALS];
    int b = SQLITE_OK;
    char what[48];
    struct store_row r;
    snprintf(what, sizeof(what), "job %lld trajectory", (long long)job_id);
    r = (struct store_row){0, err, errlen, what};
    store_bind_int64(st, &b, 1, job_id);
    if (b != SQLITE_OK)
        return store_bound(s, st, b, err, errlen, what);
    return store_collect(s, st, &r, build_job_eval, array);
}

int store_job_evals(struct store *s, int64_t job_id, json_t **array, char *err, size_t errlen)
{
    sqlite3_stmt *st = s->st[ST_JOB_EXISTS];
    int b = SQLITE_OK;
    int rc;

    *array = NULL;
    store_bind_int64(st, &b, 1, job_id);
    rc = b == SQLITE_OK ? sqlite3_step(st) : b;
    store_reset(st);
    if (rc == SQLITE_DONE)
        return store_fail(err, errlen, STORE_ENOTFOUND, "job %lld: no such job", (long long)job_id);
    if (rc != SQLITE_ROW)
        return store_db_fail(s, rc, err, errlen, "job trajectory");
    return job_evals(s, job_id, array, err, errlen);
}

/* A job with its checkpoint and trajectory. The trajectory query runs while the job query is
 * still stepping; both are statements of one connection, so they read the same snapshot. */
static json_t *build_unfinished(struct store *s, struct store_row *r, sqlite3_stmt *st)
{
    json_t *job = job_with_checkpoint(s, r, st, 1), *evals = NULL;
    if (!job)
        return NULL;
    r->rc = job_evals(s, sqlite3_column_int64(st, JC_ID), &evals, r->err, r->errlen);
    store_row_put(r, job, "evals", evals);
    if (r->rc) {
        json_decref(job);
        return NULL;
    }
    return job;
}

int store_jobs_unfinished(struct store *s, json_t **array, char *err, size_t errlen)
{
    struct store_row r = {0, err, errlen, "unfinished jobs"};
    *array = NULL;
    return store_collect(s, s->st[ST_JOBS_UNFINISHED], &r, build_unfinished, array);
}
