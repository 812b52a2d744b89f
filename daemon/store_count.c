/* store_count.c: how many jobs the store holds in each state (store.h, store_job_counts): one
 * aggregate query, whatever the number of jobs, so that server.info costs the same with ten
 * jobs stored as with a million.
 */
#include <string.h>

#include <sqlite3.h>

#include "store_int.h"

int store_job_counts(struct store *s, const char *const *states, size_t n, int64_t *counts,
                     char *err, size_t errlen)
{
    static const char sql[] = "SELECT state, count(*) FROM jobs GROUP BY state";
    sqlite3_stmt *st = NULL;
    int rc = sqlite3_prepare_v2(s->db, sql, -1, &st, NULL);
    size_t i;

    for (i = 0; i < n; i++)
        counts[i] = 0;
    if (rc != SQLITE_OK)
        return store_db_fail(s, rc, err, errlen, "job counts");
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
        const char *state = (const char *)sqlite3_column_text(st, 0);
        for (i = 0; state && i < n; i++)
            if (!strcmp(state, states[i]))
                counts[i] = sqlite3_column_int64(st, 1);
    }
    rc = rc == SQLITE_DONE ? 0 : store_db_fail(s, rc, err, errlen, "job counts");
    sqlite3_finalize(st);
    return rc;
}
