/* store_eval.c: geometries by content hash, evaluations (the clone cache) and what the store
 * knows of a geometry's history (store.h). The SQL is store.c's; rows are read back through
 * store_row.c.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <sqlite3.h>

#include "../mesh/metric_json.h"
#include "../util/sha256.h"
#include "clone_key.h"
#include "store_int.h"

/* 0, or STORE_EINVAL naming `what` when `hash` is not a sha256 in lowercase hex. */
static int check_hash(const char *hash, const char *what, char *err, size_t errlen)
{
    if (sha256_is_hex(hash))
        return 0;
    return store_fail(err, errlen, STORE_EINVAL, "%s: expected 64 lowercase hex digits", what);
}

/* ---- geometries ---- */

int store_geometry_put(struct store *s, const char *hash, const char *format, const void *content,
                       size_t len, char *err, size_t errlen)
{
    sqlite3_stmt *st;
    int b = SQLITE_OK;
    char actual[65];
    int rc;

    if ((rc = check_hash(hash, "geometry hash", err, errlen)) < 0)
        return rc;
    if ((rc = store_check_name(format, "geometry format", err, errlen)) < 0)
        return rc;
    if (!content || len == 0)
        return store_fail(err, errlen, STORE_EINVAL, "geometry %.12s: empty content", hash);
    if (len > STORE_VALUE_MAX)
        return store_fail(err, errlen, STORE_ETOOBIG, "geometry %.12s: %zu bytes, at most %u", hash,
                          len, STORE_VALUE_MAX);
    sha256_hex(content, len, actual);
    if (strcmp(actual, hash) != 0)
        return store_fail(err, errlen, STORE_EINVAL,
                          "geometry %.12s: the hash does not match the content (sha256 %.12s)",
                          hash, actual);

    if ((rc = store_tx_begin(s, err, errlen)) < 0)
        return rc;
    st = s->st[ST_GEOMETRY_PUT];
    store_bind_text(st, &b, 1, hash);
    store_bind_text(st, &b, 2, format);
    store_bind_int64(st, &b, 3, (sqlite3_int64)len);
    store_bind_blob(st, &b, 4, content, len);
    rc = store_bound(s, st, b, err, errlen, "store geometry");
    if (rc == 0)
        rc = store_exec(s, st, err, errlen, "store geometry");
    if (rc == 0 && sqlite3_changes(s->db) == 0) {
        /* Stored already: the same bytes, so the same geometry — unless it came as another
         * format, which would make one hash mean two different models to the meshers. */
        st = s->st[ST_GEOMETRY_FORMAT];
        store_bind_text(st, &b, 1, hash);
        rc = b == SQLITE_OK ? sqlite3_step(st) : b;
        if (rc == SQLITE_ROW) {
            const char *stored = (const char *)sqlite3_column_text(st, 0);
            rc = stored && strcmp(stored, format) == 0
                     ? 0
                     : store_fail(err, errlen, STORE_ECONFLICT,
                                  "geometry %.12s: already stored as format '%s', not '%s'", hash,
                                  stored ? stored : "?", format);
        } else {
            rc = store_db_fail(s, rc, err, errlen, "store geometry");
        }
        store_reset(st);
    }
    return store_tx_end(s, rc, err, errlen);
}

int store_geometry_get(struct store *s, const char *hash, char **content, size_t *len,
                       char format[STORE_NAME_MAX + 1], char *err, size_t errlen)
{
    sqlite3_stmt *st = s->st[ST_GEOMETRY_GET];
    int b = SQLITE_OK;
    char actual[65];
    int rc;

    *content = NULL;
    *len = 0;
    if ((rc = check_hash(hash, "geometry hash", err, errlen)) < 0)
        return rc;
    store_bind_text(st, &b, 1, hash);
    rc = b == SQLITE_OK ? sqlite3_step(st) : b;
    if (rc == SQLITE_DONE) {
        rc = store_fail(err, errlen, STORE_ENOTFOUND, "geometry %.12s: not stored", hash);
        goto out;
    }
    if (rc != SQLITE_ROW) {
        rc = store_db_fail(s, rc, err, errlen, "read geometry");
        goto out;
    }
    if (format) {
        const char *f = (const char *)sqlite3_column_text(st, 0);
        if (!f || strlen(f) > STORE_NAME_MAX) {
            rc = store_fail(err, errlen, STORE_ECORRUPT, "geometry %.12s: bad format column", hash);
            goto out;
        }
        strcpy(format, f);
    }
    rc = store_col_copy(st, 2, content, len);
    if (rc == STORE_ENOMEM) {
        store_fail(err, errlen, rc, "geometry %.12s: out of memory", hash);
        goto out;
    }
    if (rc < 0 || *len != (size_t)sqlite3_column_int64(st, 1))
        rc = store_fail(err, errlen, STORE_ECORRUPT, "geometry %.12s: stored size does not match",
                        hash);
    else if (sha256_hex(*content, *len, actual), strcmp(actual, hash) != 0)
        rc = store_fail(err, errlen, STORE_ECORRUPT,
                        "geometry %.12s: stored content does not match its hash", hash);
out:
    store_reset(st);
    if (rc < 0) {
        free(*content);
        *content = NULL;
        *len = 0;
    }
    return rc;
}

/* ---- evaluations ---- */

void store_eval_clear(struct store_eval *e)
{
    if (!e)
        return;
    free(e->reason);
    json_decref(e->params);
    memset(e, 0, sizeof(*e));
}

/* The current row of `st` (columns EVAL_ROW) into *out. Returns 0 or STORE_ECORRUPT /
 * STORE_ENOMEM with the message in err; *out then holds what was read (store_eval_clear it). */
static int eval_read(sqlite3_stmt *st, struct store_eval *out, char *err, size_t errlen)
{
    char what[40], msg[200];
    struct store_row r;
    const char *status, *text;
    json_t *stats = NULL;

    out->id = sqlite3_column_int64(st, 0);
    snprintf(what, sizeof(what), "evaluation %lld", (long long)out->id);
    r = (struct store_row){0, err, errlen, what};
    status = (const char *)sqlite3_column_text(st, 1);
    if (status && strcmp(status, "ok") == 0) {
        out->status = STORE_EVAL_OK;
        stats = store_col_json(&r, st, 4, "stats");
        if (!r.rc && metric_stats_from_json(stats, &out->stats, msg, sizeof(msg)) < 0)
            r.rc = store_fail(err, errlen, STORE_ECORRUPT, "%s: %s", what, msg);
    } else if (status && strcmp(status, "failed") == 0) {
        const char *reason = (const char *)sqlite3_column_text(st, 2);
        out->status = STORE_EVAL_FAILED;
        out->reason = strdup(reason ? reason : "");
        if (!out->reason)
            r.rc = store_fail(err, errlen, STORE_ENOMEM, "%s: out of memory", what);
    } else {
        r.rc = store_fail(err, errlen, STORE_ECORRUPT, "%s: bad status", what);
    }
    if (!r.rc)
        out->params = store_col_json(&r, st, 3, "params");
    out->mesh_ms = sqlite3_column_type(st, 5) == SQLITE_NULL ? NAN : sqlite3_column_double(st, 5);
    out->score_ms = sqlite3_column_type(st, 6) == SQLITE_NULL ? NAN : sqlite3_column_double(st, 6);
    out->first_job = sqlite3_column_int64(st, 7); /* NULL reads as 0 */
    text = (const char *)sqlite3_column_text(st, 8);
    if (!r.rc && text && !sha256_is_hex(text))
        r.rc = store_fail(err, errlen, STORE_ECORRUPT, "%s: mesh_sha256 is not a sha256", what);
    else if (text)
        memcpy(out->mesh_sha256, text, 65);
    text = (const char *)sqlite3_column_text(st, 9);
    if (!r.rc && !sha256_is_hex(text))
        r.rc = store_fail(err, errlen, STORE_ECORRUPT, "%s: clone_key is not a sha256", what);
    else if (text)
        memcpy(out->clone_key, text, 65);
    json_decref(stats);
    return r.rc;
}

/* Steps `st` (bound) once into *out: 0, STORE_ENOTFOUND (message `missing`), or an error. */
static int eval_one(struct store *s, sqlite3_stmt *st, int b, struct store_eval *out,
                    const char *missing, char *err, size_t errlen)
{
    int rc = b == SQLITE_OK ? sqlite3_step(st) : b;
    if (rc == SQLITE_DONE)
        rc = store_fail(err, errlen, STORE_ENOTFOUND, "%s", missing);
    else if (rc != SQLITE_ROW)
        rc = store_db_fail(s, rc, err, errlen, "look up evaluation");
    else
        rc = eval_read(st, out, err, errlen);
    store_reset(st);
    if (rc < 0)
        store_eval_clear(out);
    return rc;
}

int store_eval_lookup(struct store *s, const char *clone_key, struct store_eval *out, char *err,
                      size_t errlen)
{
    sqlite3_stmt *st = s->st[ST_EVAL_LOOKUP];
    int b = SQLITE_OK;
    char missing[64];
    int rc;

    memset(out, 0, sizeof(*out));
    if ((rc = check_hash(clone_key, "clone key", err, errlen)) < 0)
        return rc;
    snprintf(missing, sizeof missing, "clone key %.12s: no evaluation", clone_key);
    store_bind_text(st, &b, 1, clone_key);
    return eval_one(s, st, b, out, missing, err, errlen);
}

int store_eval_get(struct store *s, int64_t id, struct store_eval *out, char *err,
                   size_t errlen)
{
    sqlite3_stmt *st = s->st[ST_EVAL_GET];
    int b = SQLITE_OK;
    char missing[64];

    memset(out, 0, sizeof(*out));
    snprintf(missing, sizeof missing, "evaluation %lld: no such evaluation", (long long)id);
    store_bind_int64(st, &b, 1, id);
    return eval_one(s, st, b, out, missing, err, errlen);
}

int store_eval_history(struct store *s, const char *geometry_hash, const char *adapter,
                       const char *mesher_version, int64_t before, int limit,
                       store_eval_cb *cb, void *data, char *err, size_t errlen)
{
    sqlite3_stmt *st = s->st[ST_EVAL_HISTORY];
    int b = SQLITE_OK;
    int rc;

    if ((rc = check_hash(geometry_hash, "history: geometry hash", err, errlen)) < 0)
        return rc;
    if ((rc = store_check_name(adapter, "history adapter", err, errlen)) < 0 ||
        (rc = store_check_name(mesher_version, "history mesher version", err, errlen)) < 0)
        return rc;
    if (limit < 1)
        return store_fail(err, errlen, STORE_EINVAL, "history: limit %d is below 1", limit);
    store_bind_text(st, &b, 1, geometry_hash);
    store_bind_text(st, &b, 2, adapter);
    store_bind_text(st, &b, 3, mesher_version);
    store_bind_int64(st, &b, 4, before);
    store_bind_int(st, &b, 5, limit);
    if ((rc = store_bound(s, st, b, err, errlen, "read the history")) < 0)
        return rc;
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
        struct store_eval e = {0};
        rc = eval_read(st, &e, err, errlen);
        if (rc == 0)
            rc = cb(&e, data);
        store_eval_clear(&e);
        if (rc != 0)
            break;
    }
    if (rc == SQLITE_DONE)
        rc = 0;
    else if (rc > 0)
        rc = store_db_fail(s, rc, err, errlen, "read the history");
    store_reset(st);
    return rc;
}

int store_eval_put(struct store *s, const struct store_eval_new *e, int64_t *id, char *err,
                   size_t errlen)
{
    sqlite3_stmt *st;
    int b = SQLITE_OK;
    char key[65], *params = NULL, *stats = NULL, *reason = NULL;
    json_t *stats_json = NULL;
    int rc, ok;

    *id = 0;
    if ((rc = check_hash(e->geometry_hash, "evaluation: geometry hash", err, errlen)) < 0)
        return rc;
    if ((rc = store_check_name(e->adapter, "evaluation adapter", err, errlen)) < 0 ||
        (rc = store_check_name(e->mesher_version, "evaluation mesher version", err, errlen)) < 0)
        return rc;
    ok = e->status == STORE_EVAL_OK;
    if (!ok && e->status != STORE_EVAL_FAILED)
        return store_fail(err, errlen, STORE_EINVAL, "evaluation: status %d", (int)e->status);
    if (ok && !e->stats)
        return store_fail(err, errlen, STORE_EINVAL, "evaluation: ok without statistics");
    if (e->mesh_sha256 &&
        (rc = check_hash(e->mesh_sha256, "evaluation: mesh sha256", err, errlen)) < 0)
        return rc;
    if (!ok && (!e->reason || !*e->reason))
        return store_fail(err, errlen, STORE_EINVAL, "evaluation: failed without a reason");
    /* A given key is used as given, not recomputed from the fields: the caller may key on more
     * than the stored parameters (the scheduler adds the oversize edge limit, which changes
     * the raw statistics but is not a mesher parameter). */
    if (e->clone_key) {
        if ((rc = check_hash(e->clone_key, "evaluation: clone key", err, errlen)) < 0)
            return rc;
        memcpy(key, e->clone_key, sizeof(key));
    } else {
        rc = clone_key(e->geometry_hash, e->adapter, e->mesher_version, e->params, key, err,
                       errlen);
        if (rc < 0)
            return rc == CLONE_KEY_ENOMEM ? STORE_ENOMEM : STORE_EINVAL;
    }
    params = clone_key_params_canonical(e->params, err, errlen);
    if (!params)
        return STORE_EINVAL; /* err says why: not numbers, or (rarely) out of memory */
    if (ok) {
        stats_json = metric_stats_to_json(e->stats);
        rc = stats_json ? store_dump_json(stats_json, JSON_SORT_KEYS, &stats, "evaluation stats",
                                          err,
                                          errlen)
                        : store_fail(err, errlen, STORE_ENOMEM, "evaluation stats: out of memory");
    } else {
        rc = store_clean_text(e->reason, &reason);
        if (rc < 0)
            store_fail(err, errlen, rc, "evaluation reason: out of memory");
    }
    if (rc < 0)
        goto out;

    if ((rc = store_tx_begin(s, err, errlen)) < 0)
        goto out;
    st = s->st[ST_EVAL_PUT];
again:
    store_bind_text(st, &b, 1, key);
    store_bind_text(st, &b, 2, e->geometry_hash);
    store_bind_text(st, &b, 3, e->adapter);
    store_bind_text(st, &b, 4, e->mesher_version);
    store_bind_text(st, &b, 5, params);
    store_bind_text(st, &b, 6, ok ? "ok" : "failed");
    store_bind_text(st, &b, 7, reason);
    store_bind_text(st, &b, 8, stats);
    store_bind_real(st, &b, 9, e->mesh_ms >= 0 ? e->mesh_ms : NAN);
    store_bind_real(st, &b, 10, e->score_ms >= 0 ? e->score_ms : NAN);
    store_bind_id(st, &b, 11, e->first_job);
    store_bind_text(st, &b, 12, e->mesh_sha256);
    rc = b == SQLITE_OK ? sqlite3_step(st) : b;
    store_reset(st);
    if (rc == SQLITE_CONSTRAINT_FOREIGNKEY)
        rc = store_fail(err, errlen, STORE_ENOTFOUND,
                        "evaluation: geometry %.12s is not stored or job %lld does not exist",
                        e->geometry_hash, (long long)e->first_job);
    else if (rc != SQLITE_DONE)
        rc = store_db_fail(s, rc, err, errlen, "store evaluation");
    else
        rc = 0;
    if (rc == 0 && e->replace_failure && st == s->st[ST_EVAL_PUT] &&
        sqlite3_changes(s->db) == 0) {
        /* The key is taken: by a failure this one may replace (the same bindings, in the same
         * transaction), or by a result that stays. */
        st = s->st[ST_EVAL_REPLACE];
        goto again;
    }
    if (rc == 0) {
        /* Inserted, replaced or already there: either way the row holding the key is the
         * answer, read in the same write transaction so no other writer can come between. */
        st = s->st[ST_EVAL_ID];
        store_bind_text(st, &b, 1, key);
        rc = b == SQLITE_OK ? sqlite3_step(st) : b;
        if (rc == SQLITE_ROW) {
            *id = sqlite3_column_int64(st, 0);
            rc = 0;
        } else {
            rc = store_db_fail(s, rc, err, errlen, "store evaluation");
        }
        store_reset(st);
    }
    rc = store_tx_end(s, rc, err, errlen);
    if (rc < 0)
        *id = 0;
out:
    json_decref(stats_json);
    free(stats);
    free(reason);
    free(params);
    return rc;
}

/* Column i, "3,7,12" (group_concat of job ids), as a JSON array of integers; NULL (no job)
 * is []. */
static json_t *job_ids(struct store_row *r, sqlite3_stmt *st, int i)
{
    const char *t = (const char *)sqlite3_column_text(st, i);
    json_t *a = r->rc ? NULL : json_array();
    char *end;
    if (!a) {
        if (!r->rc)
            store_row_fail(r, STORE_ENOMEM, "%s: out of memory", "history jobs");
        return NULL;
    }
    while (t && *t) {
        long long id = strtoll(t, &end, 10);
        if (end == t || id <= 0 || (*end && *end != ',')) {
            json_decref(a);
            store_row_fail(r, STORE_ECORRUPT, "column %s is not a list of job ids", "jobs");
            return NULL;
        }
        if (json_array_append_new(a, json_integer(id)) < 0) {
            json_decref(a);
            store_row_fail(r, STORE_ENOMEM, "%s: out of memory", "history jobs");
            return NULL;
        }
        t = *end ? end + 1 : end;
    }
    return a;
}

static json_t *build_history(struct store *s, struct store_row *r, sqlite3_stmt *st)
{
    json_t *o = json_object();
    (void)s;
    if (!o) {
        store_row_fail(r, STORE_ENOMEM, "%s: out of memory", "history");
        return NULL;
    }
    store_row_put(r, o, "id", store_col_int(st, 0));
    store_row_put(r, o, "adapter", store_col_text(r, st, 1, "adapter"));
    store_row_put(r, o, "mesher_version", store_col_text(r, st, 2, "mesher_version"));
    store_row_put(r, o, "created", store_col_text(r, st, 3, "created"));
    store_row_put(r, o, "first_job", store_col_int(st, 4));
    store_row_put(r, o, "project", store_col_text(r, st, 5, "project"));
    store_row_put(r, o, "jobs", job_ids(r, st, 6));
    if (sqlite3_column_type(st, 7) == SQLITE_INTEGER) {
        json_t *name = store_col_text(r, st, 8, "area name");
        store_row_put(r, o, "area",
                      name ? json_pack("{s:I, s:o}", "surface",
                                       (json_int_t)sqlite3_column_int64(st, 7), "name", name)
                           : NULL);
    }
    store_eval_fields(r, o, st, 9);
    if (r->rc) {
        json_decref(o);
        return NULL;
    }
    return o;
}

int store_history_query(struct store *s, const char *geometry_hash, const char *adapter,
                        const char *area, int limit, json_t **array, char *err, size_t errlen)
{
    sqlite3_stmt *st = s->st[ST_HISTORY];
    int b = SQLITE_OK;
    struct store_row r = {0, err, errlen, "history"};
    int rc;

    *array = NULL;
    if ((rc = check_hash(geometry_hash, "history: geometry hash", err, errlen)) < 0)
        return rc;
    if (adapter && (rc = store_check_name(adapter, "history adapter", err, errlen)) < 0)
        return rc;
    if (limit < 1 || limit > STORE_LIST_MAX)
        return store_fail(err, errlen, STORE_EINVAL, "history: limit %d is not in 1..%d", limit,
                          STORE_LIST_MAX);
    store_bind_text(st, &b, 1, geometry_hash);
    store_bind_text(st, &b, 2, adapter);
    store_bind_int(st, &b, 3, limit);
    store_bind_text(st, &b, 4, area);
    if ((rc = store_bound(s, st, b, err, errlen, "history")) < 0)
        return rc;
    return store_collect(s, st, &r, build_history, array);
}
