/* test_store.c: daemon/store.c and daemon/clone_key.c against a real SQLite file in a temporary
 * directory: schema and versions, refusals, the clone cache, jobs and their trajectories, resume
 * after reopening, and the canonical parameter text behind the clone key. */
#include <criterion/criterion.h>
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "../daemon/clone_key.h"
#include "../daemon/store.h"
#include "../daemon/store_int.h" /* the connection itself, to lower its length limit */
#include "../mesh/metric_json.h"
#include "../util/file.h"
#include "../util/sha256.h"

static char dir[64], db_path[128];
static char err[512];

static void setup(void)
{
    strcpy(dir, "/tmp/test_store.XXXXXX");
    cr_assert_not_null(mkdtemp(dir), "mkdtemp: %s", strerror(errno));
    snprintf(db_path, sizeof(db_path), "%s/meshtune.db", dir);
}

static void teardown(void)
{
    char p[160];
    const char *suffix[] = {"", "-wal", "-shm", "-journal"};
    for (size_t i = 0; i < 4; i++) {
        snprintf(p, sizeof(p), "%s%s", db_path, suffix[i]);
        unlink(p);
    }
    rmdir(dir);
}

TestSuite(store, .init = setup, .fini = teardown);

static struct store *open_store(void)
{
    struct store *s = NULL;
    int rc = store_open(db_path, &s, err, sizeof(err));
    cr_assert_eq(rc, 0, "store_open: %s", err);
    return s;
}

/* A raw connection to check what the store wrote, as an operator's sqlite3 shell would. */
static int64_t raw_int(const char *sql)
{
    sqlite3 *db;
    sqlite3_stmt *st;
    int64_t v = -1;
    cr_assert_eq(sqlite3_open(db_path, &db), SQLITE_OK);
    cr_assert_eq(sqlite3_prepare_v2(db, sql, -1, &st, NULL), SQLITE_OK, "%s", sqlite3_errmsg(db));
    if (sqlite3_step(st) == SQLITE_ROW)
        v = sqlite3_column_int64(st, 0);
    sqlite3_finalize(st);
    sqlite3_close(db);
    return v;
}

static void raw_exec(const char *sql)
{
    sqlite3 *db;
    char *msg = NULL;
    cr_assert_eq(sqlite3_open(db_path, &db), SQLITE_OK);
    cr_assert_eq(sqlite3_exec(db, sql, NULL, NULL, &msg), SQLITE_OK, "%s", msg);
    sqlite3_close(db);
}

static void file_hash(const char *path, char hex[65])
{
    char *buf = NULL;
    size_t n = 0;
    cr_assert_eq(file_read(path, 0, &buf, &n), 0, "%s", path);
    sha256_hex(buf, n, hex);
    free(buf);
}

static const char geo_text[] = "Point(1) = {0, 0, 0, 0.1};\nPoint(2) = {1, 0, 0, 0.1};\n";
static char geo_hash[65];

static void put_geometry(struct store *s)
{
    sha256_hex(geo_text, strlen(geo_text), geo_hash);
    cr_assert_eq(store_geometry_put(s, geo_hash, "geo", geo_text, strlen(geo_text), err,
                                    sizeof(err)),
                 0, "%s", err);
}

/* Statistics with values that do not print short, and NAN where a statistic does not apply. */
static void sample_stats(struct metric_stats *st, double salt)
{
    memset(st, 0, sizeof(*st));
    st->nodes = 121;
    st->elements = 100;
    st->quads = 98;
    st->triangles = 2;
    st->inverted = 1;
    st->interior4 = 70;
    st->boundary2 = 36;
    st->area = 1.0 / 3.0 + salt;
    st->aspect_ratio_mean = 1.1234567890123457;
    st->aspect_ratio_dev = 0.1;
    st->corner_angle_excess_mean = 7.000000000000001;
    st->corner_angle_excess_dev = 2.5e-7;
    st->parallel_deviation_mean = 3.3;
    st->parallel_deviation_dev = NAN;
    st->shape_elements = 99;
    st->shape_quads = 97;
    st->max_edge = 0.15;
    st->oversize = 3;
    st->longest_edge = 0.2718281828459045;
}

static json_t *params_of(double maxh, int algorithm)
{
    return json_pack("{s:f, s:i, s:f}", "Mesh.CharacteristicLengthMax", maxh, "Mesh.Algorithm",
                     algorithm, "Mesh.RecombineAll", 1.0);
}

static int64_t put_eval(struct store *s, const json_t *params, int ok, int64_t job)
{
    struct metric_stats st;
    struct store_eval_new e = {0};
    int64_t id = 0;
    sample_stats(&st, 0);
    e.geometry_hash = geo_hash;
    e.adapter = "gmsh";
    e.mesher_version = "4.11.1";
    e.params = params;
    e.status = ok ? STORE_EVAL_OK : STORE_EVAL_FAILED;
    e.stats = ok ? &st : NULL;
    e.reason = ok ? NULL : "mesher crashed: SIGSEGV";
    e.mesh_ms = 12.5;
    e.score_ms = 0.25;
    e.first_job = job;
    cr_assert_eq(store_eval_put(s, &e, &id, err, sizeof(err)), 0, "%s", err);
    cr_assert_gt(id, 0);
    return id;
}

static int64_t new_job(struct store *s, const char *project, int priority)
{
    json_t *spec = json_pack("{s:s, s:{s:i}, s:i}", "adapter", "gmsh", "ga", "population", 8,
                             "seed", 42);
    int64_t id = 0;
    cr_assert_eq(store_job_create(s, project, priority, spec, geo_hash, "gmsh", &id, err,
                                  sizeof(err)),
                 0, "%s", err);
    json_decref(spec);
    cr_assert_gt(id, 0);
    return id;
}

static void key_of(const json_t *params, char key[65])
{
    cr_assert_eq(clone_key(geo_hash, "gmsh", "4.11.1", params, key, err, sizeof(err)), 0, "%s",
                 err);
}

/* What takes a fresh file back to schema version 5: no checkpoint history rows. */
#define UNDO_VERSION_6 \
    "DROP TABLE job_ga_history; ALTER TABLE jobs DROP COLUMN checkpoint_history; "

/* ---- opening, versions, refusals ---- */

Test(store, fresh_file_gets_the_schema_in_wal_mode)
{
    struct store *s = open_store();
    store_close(s);
    cr_expect_eq(raw_int("PRAGMA user_version"), store_schema_version());
    cr_expect_eq(raw_int("PRAGMA application_id"), 0x4d534854);
    cr_expect_eq(raw_int("SELECT count(*) FROM sqlite_schema WHERE type = 'table' AND name IN"
                         " ('geometries', 'evaluations', 'jobs', 'job_evals')"),
                 4);
    /* journal_mode = WAL is persistent in the file; the header says so (bytes 18-19 = 2). */
    cr_expect_eq(raw_int("SELECT 1 FROM pragma_journal_mode WHERE journal_mode = 'wal'"), 1);
}

static long file_size(const char *suffix);

/* A commit that takes the WAL past SQLite's 1000-page threshold does not copy the WAL into the
 * database file itself (with its fdatasync, on the daemon's loop): the store's checkpoint
 * thread does, after the commit. Held, the database file stays as it was; released, the pages
 * arrive. */
Test(store, wal_checkpoint_runs_on_its_thread_never_inside_a_commit)
{
    struct store *s = open_store();
    uint64_t before = store_wal_checkpoints(s, 0, 0);
    long db0 = file_size("");
    size_t n = 6u << 20; /* about 1500 pages */
    char *big = malloc(n), hash[65];
    cr_assert_not_null(big);
    for (size_t i = 0; i < n; i++)
        big[i] = (char)('a' + (i * 2654435761u >> 13) % 26);
    sha256_hex(big, n, hash);
    store_wal_hold(s, 1);
    cr_assert_eq(store_tx_begin(s, err, sizeof(err)), 0, "%s", err);
    cr_assert_eq(store_geometry_put(s, hash, "geo", big, n, err, sizeof(err)), 0, "%s", err);
    cr_assert_eq(store_tx_commit(s, err, sizeof(err)), 0, "%s", err);
    cr_expect_eq(file_size(""), db0, "the commit checkpointed (%ld -> %ld bytes)", db0,
                 file_size(""));
    cr_expect_gt(file_size("-wal"), (long)n, "the WAL holds the commit");
    store_wal_hold(s, 0);
    cr_expect_gt(store_wal_checkpoints(s, before, 10000), before, "no checkpoint within 10 s");
    cr_expect_gt(file_size(""), (long)n, "the checkpoint copied the pages");
    store_close(s);
    /* Committed and checkpointed, readable by anyone. */
    cr_expect_eq(raw_int("SELECT length(content) FROM geometries"), (int64_t)n);
    free(big);
}

Test(store, reopen_keeps_data_and_does_not_migrate_again)
{
    struct store *s = open_store();
    json_t *job;
    int64_t id;
    put_geometry(s);
    id = new_job(s, "turbine", 0);
    store_close(s);

    s = open_store();
    cr_assert_eq(store_job_get(s, id, &job, err, sizeof(err)), 0, "%s", err);
    cr_expect_str_eq(json_string_value(json_object_get(job, "project")), "turbine");
    json_decref(job);
    store_close(s);
    cr_expect_eq(raw_int("SELECT count(*) FROM jobs"), 1);
}

Test(store, newer_schema_version_is_refused_and_the_file_left_untouched)
{
    char before[65], after[65];
    struct store *s = NULL;
    /* A file as a future meshtuned would leave it: ours, version 99, rollback-journal mode (so
     * the WAL switch would show as a change in the header). */
    raw_exec("PRAGMA application_id = 1297303636; PRAGMA user_version = 99;"
             " CREATE TABLE future(x)");
    file_hash(db_path, before);
    cr_expect_eq(store_open(db_path, &s, err, sizeof(err)), STORE_EVERSION);
    cr_expect_null(s);
    cr_expect(strstr(err, db_path) != NULL, "%s", err);
    cr_expect(strstr(err, "99") != NULL, "%s", err);
    file_hash(db_path, after);
    cr_expect_str_eq(before, after);
    cr_expect_eq(raw_int("SELECT 1 FROM pragma_journal_mode WHERE journal_mode = 'delete'"), 1);
}

Test(store, garbage_file_is_refused_naming_its_path)
{
    struct store *s = NULL;
    FILE *f = fopen(db_path, "wb");
    for (int i = 0; i < 200; i++)
        fputs("this is not an SQLite database, it is a geometry file\n", f);
    fclose(f);
    cr_expect_eq(store_open(db_path, &s, err, sizeof(err)), STORE_ECORRUPT, "%s", err);
    cr_expect_null(s);
    cr_expect(strstr(err, db_path) != NULL, "%s", err);
    cr_expect(strstr(err, "not an SQLite database") != NULL, "%s", err);
}

Test(store, someone_elses_sqlite_database_is_refused)
{
    struct store *s = NULL;
    raw_exec("CREATE TABLE photos(id INTEGER PRIMARY KEY, data BLOB)");
    cr_expect_eq(store_open(db_path, &s, err, sizeof(err)), STORE_ECORRUPT);
    cr_expect(strstr(err, "not meshtune's") != NULL, "%s", err);
    cr_expect_eq(raw_int("SELECT count(*) FROM sqlite_schema"), 1);
}

Test(store, unopenable_path_is_named)
{
    struct store *s = NULL;
    snprintf(db_path, sizeof(db_path), "%s/no/such/dir/x.db", dir);
    cr_expect_lt(store_open(db_path, &s, err, sizeof(err)), 0);
    cr_expect(strstr(err, db_path) != NULL, "%s", err);
    snprintf(db_path, sizeof(db_path), "%s/meshtune.db", dir); /* for teardown */
}

/* ---- geometries ---- */

Test(store, geometry_put_is_idempotent_and_get_returns_a_copy)
{
    struct store *s = open_store();
    char format[STORE_NAME_MAX + 1], *content;
    size_t len;
    put_geometry(s);
    put_geometry(s);
    cr_expect_eq(store_geometry_get(s, geo_hash, &content, &len, format, err, sizeof(err)), 0,
                 "%s", err);
    cr_expect_eq(len, strlen(geo_text));
    cr_expect_str_eq(content, geo_text); /* NUL-terminated */
    cr_expect_str_eq(format, "geo");
    free(content);
    store_close(s);
    cr_expect_eq(raw_int("SELECT count(*) FROM geometries"), 1);
}

Test(store, geometry_refusals)
{
    struct store *s = open_store();
    char other[65], *content = (char *)"x";
    size_t len = 1;
    put_geometry(s);
    cr_expect_eq(store_geometry_put(s, geo_hash, "step", geo_text, strlen(geo_text), err,
                                    sizeof(err)),
                 STORE_ECONFLICT);
    cr_expect(strstr(err, "'geo'") != NULL, "%s", err);
    cr_expect_eq(store_geometry_put(s, geo_hash, "geo", "other", 5, err, sizeof(err)),
                 STORE_EINVAL);
    cr_expect(strstr(err, "does not match") != NULL, "%s", err);
    cr_expect_eq(store_geometry_put(s, "ABC", "geo", "x", 1, err, sizeof(err)), STORE_EINVAL);
    sha256_hex("nothing", 7, other);
    cr_expect_eq(store_geometry_get(s, other, &content, &len, NULL, err, sizeof(err)),
                 STORE_ENOTFOUND);
    cr_expect_null(content);
    store_close(s);
}

Test(store, geometry_tampered_in_the_file_is_reported)
{
    struct store *s = open_store();
    char *content;
    size_t len;
    put_geometry(s);
    store_close(s);
    raw_exec("UPDATE geometries SET content = CAST('Point(1) = {9, 9, 9, 0.1};' AS BLOB),"
             " size = 26");
    s = open_store();
    cr_expect_eq(store_geometry_get(s, geo_hash, &content, &len, NULL, err, sizeof(err)),
                 STORE_ECORRUPT);
    cr_expect_null(content);
    store_close(s);
}

/* ---- evaluations ---- */

Test(store, eval_put_then_lookup)
{
    struct store *s = open_store();
    json_t *params = params_of(0.1, 8);
    struct store_eval e;
    struct metric_stats want;
    char key[65], *canon;
    int64_t id;
    put_geometry(s);
    id = put_eval(s, params, 1, 0);
    key_of(params, key);
    cr_assert_eq(store_eval_lookup(s, key, &e, err, sizeof(err)), 0, "%s", err);
    cr_expect_eq(e.id, id);
    cr_expect_eq(e.status, STORE_EVAL_OK);
    cr_expect_null(e.reason);
    sample_stats(&want, 0);
    cr_expect_eq(e.stats.nodes, want.nodes);
    cr_expect_eq(e.stats.area, want.area); /* bit for bit */
    cr_expect(isnan(e.stats.parallel_deviation_dev));
    cr_expect_eq(e.mesh_ms, 12.5);
    cr_expect_eq(e.first_job, 0);
    /* The canonical values come back: 1.0 as the integer 1, and canonical again unchanged. */
    cr_expect(json_is_integer(json_object_get(e.params, "Mesh.RecombineAll")));
    cr_expect_eq(json_real_value(json_object_get(e.params, "Mesh.CharacteristicLengthMax")), 0.1);
    canon = clone_key_params_canonical(params, err, sizeof(err));
    {
        char *again = clone_key_params_canonical(e.params, err, sizeof(err));
        cr_expect_str_eq(again, canon);
        free(again);
    }
    free(canon);
    store_eval_clear(&e);
    store_eval_clear(&e); /* twice is safe */
    key[0] = key[0] == 'a' ? 'b' : 'a';
    cr_expect_eq(store_eval_lookup(s, key, &e, err, sizeof(err)), STORE_ENOTFOUND);
    json_decref(params);
    store_close(s);
}

Test(store, same_clone_key_twice_is_one_row_with_one_id)
{
    struct store *s = open_store();
    json_t *a = params_of(0.1, 8);
    /* The same values spelled differently: another key order, 8.0 for 8, 1 for 1.0. */
    json_t *b = json_pack("{s:i, s:f, s:f}", "Mesh.RecombineAll", 1, "Mesh.Algorithm", 8.0,
                          "Mesh.CharacteristicLengthMax", 0.1);
    struct metric_stats other;
    struct store_eval_new e = {0};
    struct store_eval got;
    char key[65];
    int64_t first, second;
    put_geometry(s);
    first = put_eval(s, a, 1, 0);
    /* The second writer brings different numbers (a racing job): the first row stays. */
    sample_stats(&other, 5.0);
    e.geometry_hash = geo_hash;
    e.adapter = "gmsh";
    e.mesher_version = "4.11.1";
    e.params = b;
    e.status = STORE_EVAL_OK;
    e.stats = &other;
    e.mesh_ms = NAN;
    e.score_ms = -1;
    cr_assert_eq(store_eval_put(s, &e, &second, err, sizeof(err)), 0, "%s", err);
    cr_expect_eq(second, first);
    key_of(b, key);
    cr_assert_eq(store_eval_lookup(s, key, &got, err, sizeof(err)), 0, "%s", err);
    cr_expect_eq(got.stats.area, 1.0 / 3.0);
    store_eval_clear(&got);
    store_close(s);
    cr_expect_eq(raw_int("SELECT count(*) FROM evaluations"), 1);
    json_decref(a);
    json_decref(b);
}

Test(store, a_given_clone_key_is_the_one_stored)
{
    /* The scheduler keys on the parameters plus the oversize edge limit but stores only the
     * parameters: the key it gives is the key a later lookup uses. */
    struct store *s = open_store();
    json_t *params = params_of(0.1, 8), *keyed = json_deep_copy(params);
    struct metric_stats st;
    struct store_eval_new e = {0};
    struct store_eval got;
    char key[65], plain[65];
    int64_t id;
    put_geometry(s);
    json_object_set_new(keyed, "@max_edge", json_real(0.15));
    key_of(keyed, key);
    key_of(params, plain);
    sample_stats(&st, 0);
    e.clone_key = key;
    e.geometry_hash = geo_hash;
    e.adapter = "gmsh";
    e.mesher_version = "4.11.1";
    e.params = params;
    e.status = STORE_EVAL_OK;
    e.stats = &st;
    cr_assert_eq(store_eval_put(s, &e, &id, err, sizeof(err)), 0, "%s", err);
    cr_assert_eq(store_eval_lookup(s, key, &got, err, sizeof(err)), 0, "%s", err);
    cr_expect_eq(got.id, id);
    cr_expect_null(json_object_get(got.params, "@max_edge"));
    store_eval_clear(&got);
    cr_expect_eq(store_eval_lookup(s, plain, &got, err, sizeof(err)), STORE_ENOTFOUND);
    json_decref(params);
    json_decref(keyed);
    store_close(s);
}

Test(store, failed_evaluation_is_cached_with_its_reason)
{
    struct store *s = open_store();
    json_t *params = params_of(0.01, 5);
    struct store_eval e;
    char key[65];
    int64_t id;
    put_geometry(s);
    id = put_eval(s, params, 0, 0);
    key_of(params, key);
    cr_assert_eq(store_eval_lookup(s, key, &e, err, sizeof(err)), 0, "%s", err);
    cr_expect_eq(e.id, id);
    cr_expect_eq(e.status, STORE_EVAL_FAILED);
    cr_expect_str_eq(e.reason, "mesher crashed: SIGSEGV");
    cr_expect_eq(e.stats.nodes, 0);
    store_eval_clear(&e);
    json_decref(params);
    store_close(s);
}

Test(store, eval_put_refusals)
{
    struct store *s = open_store();
    json_t *params = params_of(0.1, 8), *bad = json_pack("{s:s}", "maxh", "fine");
    struct store_eval_new e = {0};
    int64_t id = 7;
    char wrong[65];
    put_geometry(s);
    e.geometry_hash = geo_hash;
    e.adapter = "gmsh";
    e.mesher_version = "4.11.1";
    e.params = params;
    e.status = STORE_EVAL_OK; /* but no stats */
    cr_expect_eq(store_eval_put(s, &e, &id, err, sizeof(err)), STORE_EINVAL);
    cr_expect_eq(id, 0);
    e.status = STORE_EVAL_FAILED; /* but no reason */
    cr_expect_eq(store_eval_put(s, &e, &id, err, sizeof(err)), STORE_EINVAL);
    e.reason = "timeout after 30 s";
    e.clone_key = "not-a-key";
    cr_expect_eq(store_eval_put(s, &e, &id, err, sizeof(err)), STORE_EINVAL);
    cr_expect(strstr(err, "clone key") != NULL, "%s", err);
    e.clone_key = NULL;
    e.params = bad;
    cr_expect_eq(store_eval_put(s, &e, &id, err, sizeof(err)), STORE_EINVAL);
    cr_expect(strstr(err, "params.maxh") != NULL, "%s", err);
    sha256_hex("x", 1, wrong);
    e.clone_key = wrong; /* a given key does not excuse bad parameters */
    cr_expect_eq(store_eval_put(s, &e, &id, err, sizeof(err)), STORE_EINVAL);
    cr_expect(strstr(err, "params.maxh") != NULL, "%s", err);
    e.clone_key = NULL;
    e.params = params;
    e.geometry_hash = wrong; /* not stored */
    cr_expect_eq(store_eval_put(s, &e, &id, err, sizeof(err)), STORE_ENOTFOUND, "%s", err);
    json_decref(params);
    json_decref(bad);
    store_close(s);
    cr_expect_eq(raw_int("SELECT count(*) FROM evaluations"), 0);
}

Test(store, long_and_invalid_reasons_are_cleaned)
{
    struct store *s = open_store();
    json_t *params = params_of(0.2, 6);
    struct store_eval_new e = {0};
    struct store_eval got;
    char *reason = malloc(3 * STORE_TEXT_MAX), key[65];
    int64_t id;
    /* "é" repeated, with a stray 0xff early on: the cut lands on a character boundary and the
     * invalid byte becomes '?'. */
    for (int i = 0; i + 1 < 3 * STORE_TEXT_MAX; i += 2)
        reason[i] = (char)0xc3, reason[i + 1] = (char)0xa9;
    reason[3 * STORE_TEXT_MAX - 1] = '\0';
    reason[4] = (char)0xff;
    put_geometry(s);
    e.geometry_hash = geo_hash;
    e.adapter = "gmsh";
    e.mesher_version = "4.11.1";
    e.params = params;
    e.status = STORE_EVAL_FAILED;
    e.reason = reason;
    cr_assert_eq(store_eval_put(s, &e, &id, err, sizeof(err)), 0, "%s", err);
    key_of(params, key);
    cr_assert_eq(store_eval_lookup(s, key, &got, err, sizeof(err)), 0, "%s", err);
    cr_expect_leq(strlen(got.reason), STORE_TEXT_MAX);
    cr_expect_eq(got.reason[4], '?');
    {
        json_t *as_json = json_string(got.reason); /* NULL unless valid UTF-8 */
        cr_expect_not_null(as_json, "stored reason is not valid UTF-8");
        json_decref(as_json);
    }
    store_eval_clear(&got);
    free(reason);
    json_decref(params);
    store_close(s);
}

Test(store, stats_survive_the_round_trip_so_rescoring_gives_the_same_score)
{
    struct store *s = open_store();
    json_t *params = params_of(0.3, 8);
    struct metric_stats orig;
    struct metric_settings set;
    struct metric_score a, b;
    struct store_eval e;
    char key[65];
    put_geometry(s);
    put_eval(s, params, 1, 0);
    store_close(s);
    s = open_store();
    key_of(params, key);
    cr_assert_eq(store_eval_lookup(s, key, &e, err, sizeof(err)), 0, "%s", err);
    sample_stats(&orig, 0);
    /* Two different weightings: a cached evaluation is re-scored under each job's settings. */
    for (int round = 0; round < 2; round++) {
        metric_settings_default(&set);
        if (round == 1) {
            set.size = 0.1;
            set.weights.pattern = 0.5;
            set.typical.aspect_ratio_mean = 1.7;
        }
        metric_score(&orig, &set, &a);
        metric_score(&e.stats, &set, &b);
        cr_expect_eq(a.total, b.total, "round %d: %.17g vs %.17g", round, a.total, b.total);
        cr_expect_eq(a.element_quality, b.element_quality);
    }
    store_eval_clear(&e);
    json_decref(params);
    store_close(s);
}

/* ---- jobs ---- */

Test(store, job_create_state_checkpoint_get)
{
    struct store *s = open_store();
    json_t *job, *state, *params = params_of(0.1, 8);
    int64_t id, ev;
    char *msh;
    size_t len;
    put_geometry(s);
    id = new_job(s, "turbine", 3);
    ev = put_eval(s, params, 1, id);

    cr_assert_eq(store_job_get(s, id, &job, err, sizeof(err)), 0, "%s", err);
    cr_expect_str_eq(json_string_value(json_object_get(job, "state")), "queued");
    cr_expect_eq(json_integer_value(json_object_get(job, "priority")), 3);
    cr_expect_eq(json_integer_value(json_object_get(job, "generation")), 0);
    cr_expect(json_is_null(json_object_get(job, "checkpoint")));
    cr_expect(json_is_null(json_object_get(job, "best_eval")));
    cr_expect(json_is_null(json_object_get(job, "best_mesh_size")));
    cr_expect_eq(json_integer_value(json_object_get(json_object_get(job, "spec"), "seed")), 42);
    cr_expect_null(json_object_get(job, "best_mesh"));
    json_decref(job);

    cr_assert_eq(store_job_set_state(s, id, "running", NULL, NULL, err, sizeof(err)), 0, "%s",
                 err);
    /* A GA state with reals that only survive with 17 digits. */
    state = json_pack("{s:i, s:[f, f, f], s:s}", "generation", 4, "fitness", 0.1, 1.0 / 3.0,
                      -2.5e-300, "rng", "a1b2c3");
    cr_assert_eq(store_job_checkpoint(s, id, 4, state, ev, 1.0 / 7.0, err, sizeof(err)), 0, "%s",
                 err);
    cr_assert_eq(store_job_set_default_eval(s, id, ev, 2.75, err, sizeof(err)), 0, "%s", err);
    cr_assert_eq(store_job_set_best_mesh(s, id, "$MeshFormat\n4.1 0 8\n", 20, err, sizeof(err)),
                 0, "%s", err);
    cr_assert_eq(store_job_set_state(s, id, "done", "generations", NULL, err, sizeof(err)), 0);

    cr_assert_eq(store_job_get(s, id, &job, err, sizeof(err)), 0, "%s", err);
    cr_expect_str_eq(json_string_value(json_object_get(job, "state")), "done");
    cr_expect_str_eq(json_string_value(json_object_get(job, "stop_reason")), "generations");
    cr_expect(json_is_null(json_object_get(job, "error")));
    cr_expect(json_equal(json_object_get(job, "checkpoint"), state));
    cr_expect_eq(json_integer_value(json_object_get(job, "generation")), 4);
    cr_expect_eq(json_integer_value(json_object_get(job, "best_eval")), ev);
    cr_expect_eq(json_real_value(json_object_get(job, "best_score")), 1.0 / 7.0);
    cr_expect_eq(json_integer_value(json_object_get(job, "default_eval")), ev);
    cr_expect_eq(json_real_value(json_object_get(job, "default_score")), 2.75);
    cr_expect_eq(json_integer_value(json_object_get(job, "best_mesh_size")), 20);
    json_decref(job);

    /* The summary is the same row without the GA state. */
    cr_assert_eq(store_job_summary(s, id, &job, err, sizeof(err)), 0, "%s", err);
    cr_expect(json_is_null(json_object_get(job, "checkpoint")) ||
                  !json_object_get(job, "checkpoint"),
              "the summary leaves the checkpoint out");
    cr_expect_eq(json_integer_value(json_object_get(job, "best_eval")), ev);
    cr_expect_str_eq(json_string_value(json_object_get(job, "state")), "done");
    json_decref(job);
    cr_expect_eq(store_job_summary(s, id + 100, &job, err, sizeof(err)), STORE_ENOTFOUND);

    cr_assert_eq(store_job_best_mesh(s, id, &msh, &len, err, sizeof(err)), 0, "%s", err);
    cr_expect_eq(len, 20);
    cr_expect_str_eq(msh, "$MeshFormat\n4.1 0 8\n");
    free(msh);

    cr_expect_eq(store_job_get(s, id + 100, &job, err, sizeof(err)), STORE_ENOTFOUND);
    cr_expect_null(job);
    cr_expect_eq(store_job_set_state(s, id + 100, "done", NULL, NULL, err, sizeof(err)),
                 STORE_ENOTFOUND);
    cr_expect_eq(store_job_set_state(s, id, "paused", NULL, NULL, err, sizeof(err)),
                 STORE_EINVAL);
    cr_expect_eq(store_job_checkpoint(s, id, 5, state, ev + 100, 1, err, sizeof(err)),
                 STORE_ENOTFOUND, "%s", err);
    json_decref(state);
    json_decref(params);
    store_close(s);
}

Test(store, best_mesh_absent_and_job_refusals)
{
    struct store *s = open_store();
    json_t *spec = json_object();
    char *msh = (char *)"x", other[65];
    size_t len = 1;
    int64_t id = 0;
    put_geometry(s);
    cr_expect_eq(store_job_create(s, "", 0, spec, geo_hash, "gmsh", &id, err, sizeof(err)),
                 STORE_EINVAL);
    cr_expect_eq(store_job_create(s, "p", 0, json_null(), geo_hash, "gmsh", &id, err,
                                  sizeof(err)),
                 STORE_EINVAL);
    sha256_hex("nope", 4, other);
    cr_expect_eq(store_job_create(s, "p", 0, spec, other, "gmsh", &id, err, sizeof(err)),
                 STORE_ENOTFOUND);
    cr_expect(strstr(err, "not stored") != NULL, "%s", err);
    id = new_job(s, "p", 0);
    cr_expect_eq(store_job_best_mesh(s, id, &msh, &len, err, sizeof(err)), STORE_ENOTFOUND);
    cr_expect(strstr(err, "no best mesh yet") != NULL, "%s", err);
    cr_expect_null(msh);
    json_decref(spec);
    store_close(s);
}

/* pictures: the default mesh for `meshtune compare`; a job whose default evaluation came from
 * the cache reads the mesh the first job stored for that evaluation. */
Test(store, default_mesh_is_kept_and_shared_by_the_same_default_evaluation)
{
    struct store *s = open_store();
    json_t *params = params_of(0.1, 6);
    char *msh = NULL;
    size_t len = 0;
    int64_t a, b, c, ev, ev2;
    put_geometry(s);
    a = new_job(s, "p", 0);
    b = new_job(s, "p", 0);
    c = new_job(s, "p", 0);
    ev = put_eval(s, params, 1, a);
    json_decref(params);
    params = params_of(0.2, 6);
    ev2 = put_eval(s, params, 1, c);
    cr_expect_eq(store_job_default_mesh(s, a, &msh, &len, err, sizeof(err)), STORE_ENOTFOUND);
    cr_expect(strstr(err, "no default mesh stored") != NULL, "%s", err);
    cr_expect_eq(store_job_set_default_mesh(s, a, "", 0, err, sizeof(err)), STORE_EINVAL);
    cr_assert_eq(store_job_set_default_eval(s, a, ev, 6.8, err, sizeof(err)), 0, "%s", err);
    cr_assert_eq(store_job_set_default_mesh(s, a, "MESH-A", 6, err, sizeof(err)), 0, "%s", err);
    cr_assert_eq(store_job_default_mesh(s, a, &msh, &len, err, sizeof(err)), 0, "%s", err);
    cr_expect_eq(len, 6);
    cr_expect_str_eq(msh, "MESH-A");
    free(msh);
    /* b: same default evaluation, found in the cache, nothing meshed: a's mesh. */
    cr_assert_eq(store_job_set_default_eval(s, b, ev, 6.8, err, sizeof(err)), 0, "%s", err);
    cr_assert_eq(store_job_default_mesh(s, b, &msh, &len, err, sizeof(err)), 0, "%s", err);
    cr_expect_str_eq(msh, "MESH-A");
    free(msh);
    /* c: another default evaluation: not a's mesh. */
    cr_assert_eq(store_job_set_default_eval(s, c, ev2, 7.1, err, sizeof(err)), 0, "%s", err);
    cr_expect_eq(store_job_default_mesh(s, c, &msh, &len, err, sizeof(err)), STORE_ENOTFOUND);
    cr_expect_eq(store_job_default_mesh(s, 999, &msh, &len, err, sizeof(err)), STORE_ENOTFOUND);
    json_decref(params);
    store_close(s);
}

/* A best found in the store takes a stored mesh of that evaluation: another job's best or
 * default mesh of it, else one of the same mesh hash on the geometry; none stored, none taken. */
static void expect_best_mesh(struct store *s, int64_t job, const char *want)
{
    char *msh = NULL;
    size_t len = 0;
    cr_assert_eq(store_job_best_mesh(s, job, &msh, &len, err, sizeof(err)), 0, "%s", err);
    cr_expect_str_eq(msh, want);
    free(msh);
}

Test(store, a_best_takes_a_stored_mesh_of_its_evaluation_or_of_the_same_mesh)
{
    struct store *s = open_store();
    json_t *state = json_pack("{s:i}", "generation", 1), *params;
    char *msh = NULL;
    size_t len = 0;
    int64_t a = 0, b, c, d, e, ev[4];
    put_geometry(s);
    a = new_job(s, "p", 0);
    for (int i = 0; i < 4; i++) {
        params = params_of(0.1 * (i + 1), 6);
        ev[i] = put_eval(s, params, 1, a);
        json_decref(params);
    }
    b = new_job(s, "p", 0);
    c = new_job(s, "p", 0);
    d = new_job(s, "p", 0);
    e = new_job(s, "p", 0);
    cr_assert_eq(store_job_checkpoint(s, a, 1, state, ev[0], 1.0, err, sizeof(err)), 0, "%s",
                 err);
    cr_assert_eq(store_job_set_best_mesh(s, a, "MESH-A", 6, err, sizeof(err)), 0, "%s", err);
    cr_assert_eq(store_job_set_default_eval(s, d, ev[3], 2.0, err, sizeof(err)), 0, "%s", err);
    cr_assert_eq(store_job_set_default_mesh(s, d, "MESH-D", 6, err, sizeof(err)), 0, "%s", err);
    /* The same evaluation: a's best mesh. */
    cr_assert_eq(store_job_reuse_best_mesh(s, b, ev[0], err, sizeof(err)), 0, "%s", err);
    expect_best_mesh(s, b, "MESH-A");
    /* One nobody stored a mesh of: nothing taken. */
    cr_expect_eq(store_job_reuse_best_mesh(s, c, ev[1], err, sizeof(err)), STORE_ENOTFOUND);
    cr_expect_eq(store_job_best_mesh(s, c, &msh, &len, err, sizeof(err)), STORE_ENOTFOUND);
    /* Other parameters that gave the same mesh as a's best: its mesh. */
    raw_exec("UPDATE evaluations SET mesh_sha256 = '" "0123456789abcdef0123456789abcdef"
             "0123456789abcdef0123456789abcdef' WHERE id IN (1, 3)");
    cr_assert_eq(ev[0], 1);
    cr_assert_eq(ev[2], 3);
    cr_assert_eq(store_job_reuse_best_mesh(s, c, ev[2], err, sizeof(err)), 0, "%s", err);
    expect_best_mesh(s, c, "MESH-A");
    /* Another job's default mesh of it. */
    cr_assert_eq(store_job_reuse_best_mesh(s, e, ev[3], err, sizeof(err)), 0, "%s", err);
    expect_best_mesh(s, e, "MESH-D");
    json_decref(state);
    store_close(s);
}

Test(store, a_version_1_file_is_upgraded_with_the_default_mesh_column)
{
    struct store *s = open_store();
    int64_t id;
    char *msh = NULL;
    size_t len = 0;
    put_geometry(s);
    id = new_job(s, "p", 0);
    store_close(s);
    raw_exec(UNDO_VERSION_6 "ALTER TABLE jobs DROP COLUMN started;"
             " ALTER TABLE jobs DROP COLUMN finished;"
             " ALTER TABLE jobs DROP COLUMN ga_clones;"
             " ALTER TABLE jobs DROP COLUMN default_mesh; ALTER TABLE jobs DROP COLUMN observed;"
             " ALTER TABLE jobs DROP COLUMN history_before;"
             " ALTER TABLE evaluations DROP COLUMN mesh_sha256; PRAGMA user_version = 1;");
    s = open_store();
    cr_expect_eq(raw_int("PRAGMA user_version"), store_schema_version());
    cr_expect_eq(raw_int("SELECT count(*) FROM pragma_table_info('jobs') WHERE name = "
                         "'default_mesh'"), 1);
    cr_assert_eq(store_job_set_default_mesh(s, id, "M", 1, err, sizeof(err)), 0, "%s", err);
    cr_expect_eq(store_job_default_mesh(s, id, &msh, &len, err, sizeof(err)), 0, "%s", err);
    free(msh);
    store_close(s);
}

static size_t ids_in(json_t *array, int64_t *ids, size_t max)
{
    size_t i, n = json_array_size(array);
    for (i = 0; i < n && i < max; i++)
        ids[i] = json_integer_value(json_object_get(json_array_get(array, i), "id"));
    return n;
}

Test(store, job_list_filters_by_project_and_state)
{
    struct store *s = open_store();
    json_t *list;
    int64_t a, b, c, ids[8];
    put_geometry(s);
    a = new_job(s, "turbine", 0);
    b = new_job(s, "bracket", 0);
    c = new_job(s, "turbine", 0);
    cr_assert_eq(store_job_set_state(s, c, "running", NULL, NULL, err, sizeof(err)), 0);

    cr_assert_eq(store_job_list(s, NULL, NULL, &list, err, sizeof(err)), 0, "%s", err);
    cr_expect_eq(ids_in(list, ids, 8), 3);
    cr_expect(ids[0] == a && ids[1] == b && ids[2] == c);
    cr_expect_null(json_object_get(json_array_get(list, 0), "checkpoint"));
    cr_expect_not_null(json_object_get(json_array_get(list, 0), "spec"));
    json_decref(list);

    cr_assert_eq(store_job_list(s, "turbine", NULL, &list, err, sizeof(err)), 0, "%s", err);
    cr_expect_eq(ids_in(list, ids, 8), 2);
    cr_expect(ids[0] == a && ids[1] == c);
    json_decref(list);

    cr_assert_eq(store_job_list(s, "turbine", "queued", &list, err, sizeof(err)), 0, "%s", err);
    cr_expect_eq(ids_in(list, ids, 8), 1);
    cr_expect_eq(ids[0], a);
    json_decref(list);

    cr_assert_eq(store_job_list(s, NULL, "running", &list, err, sizeof(err)), 0, "%s", err);
    cr_expect_eq(ids_in(list, ids, 8), 1);
    cr_expect_eq(ids[0], c);
    json_decref(list);

    cr_assert_eq(store_job_list(s, "nobody", NULL, &list, err, sizeof(err)), 0, "%s", err);
    cr_expect_eq(json_array_size(list), 0);
    json_decref(list);

    cr_expect_eq(store_job_list(s, NULL, "sleeping", &list, err, sizeof(err)), STORE_EINVAL);
    cr_expect_null(list);
    store_close(s);
}

Test(store, job_evals_come_back_in_seq_order_with_their_evaluations)
{
    struct store *s = open_store();
    json_t *p0 = params_of(0.1, 8), *p1 = params_of(0.2, 8), *p2 = params_of(0.3, 8), *evals,
           *row, *job;
    int64_t job_id, e0, e1, e2;
    put_geometry(s);
    job_id = new_job(s, "turbine", 0);
    e0 = put_eval(s, p0, 1, job_id);
    e1 = put_eval(s, p1, 0, job_id);
    e2 = put_eval(s, p2, 1, job_id);
    /* Told out of order, as parallel evaluations finish. */
    cr_assert_eq(store_job_eval_add(s, job_id, 2, 1, e2, 1, 0.5, err, sizeof(err)), 0, "%s", err);
    cr_assert_eq(store_job_eval_add(s, job_id, 0, 0, e0, 0, 1.25, err, sizeof(err)), 0, "%s",
                 err);
    cr_assert_eq(store_job_eval_add(s, job_id, 1, 0, e1, 0, NAN, err, sizeof(err)), 0, "%s", err);
    /* A resumed job replaying seq 0 from the cache: no-op, the original clone flag stays. */
    cr_assert_eq(store_job_eval_add(s, job_id, 0, 0, e0, 1, 1.25, err, sizeof(err)), 0, "%s",
                 err);
    cr_expect_eq(store_job_eval_add(s, job_id, 0, 0, e2, 1, 0.5, err, sizeof(err)),
                 STORE_ECONFLICT);
    cr_expect_eq(store_job_eval_add(s, job_id, 3, 1, e2 + 50, 1, 0.5, err, sizeof(err)),
                 STORE_ENOTFOUND, "%s", err);

    cr_assert_eq(store_job_evals(s, job_id, &evals, err, sizeof(err)), 0, "%s", err);
    cr_assert_eq(json_array_size(evals), 3);
    for (size_t i = 0; i < 3; i++)
        cr_expect_eq(json_integer_value(json_object_get(json_array_get(evals, i), "seq")), i);
    row = json_array_get(evals, 0);
    cr_expect_eq(json_integer_value(json_object_get(row, "eval_id")), e0);
    cr_expect(json_is_false(json_object_get(row, "clone")));
    cr_expect_eq(json_real_value(json_object_get(row, "score")), 1.25);
    cr_expect_str_eq(json_string_value(json_object_get(row, "status")), "ok");
    cr_expect_eq(json_integer_value(json_object_get(json_object_get(row, "stats"), "nodes")),
                 121);
    cr_expect_eq(json_integer_value(
                     json_object_get(json_object_get(row, "params"), "Mesh.Algorithm")),
                 8);
    row = json_array_get(evals, 1);
    cr_expect_str_eq(json_string_value(json_object_get(row, "status")), "failed");
    cr_expect_str_eq(json_string_value(json_object_get(row, "reason")),
                     "mesher crashed: SIGSEGV");
    cr_expect(json_is_null(json_object_get(row, "score")));
    cr_expect(json_is_null(json_object_get(row, "stats")));
    cr_expect(json_is_true(json_object_get(json_array_get(evals, 2), "clone")));
    json_decref(evals);

    cr_assert_eq(store_job_get(s, job_id, &job, err, sizeof(err)), 0, "%s", err);
    cr_expect_eq(json_integer_value(json_object_get(job, "evaluations")), 3);
    cr_expect_eq(json_integer_value(json_object_get(job, "meshed")), 2);
    cr_expect_eq(json_integer_value(json_object_get(job, "clones")), 1);
    cr_expect_eq(json_integer_value(json_object_get(job, "failures")), 1);
    json_decref(job);

    cr_expect_eq(store_job_evals(s, job_id + 9, &evals, err, sizeof(err)), STORE_ENOTFOUND);
    json_decref(p0);
    json_decref(p1);
    json_decref(p2);
    store_close(s);
}

/* An area job's child carries its area in its spec ("area"): the history names it, and can be
 * cut to one area by its surface tag or its name. A spec SQLite cannot read names none. */
Test(store, history_names_and_filters_areas)
{
    struct store *s = open_store();
    json_t *p0 = params_of(0.1, 8), *p1 = params_of(0.2, 8), *p2 = params_of(0.3, 8);
    json_t *spec = json_pack("{s:s, s:{s:i, s:s}}", "adapter", "gmsh", "area", "surface", 7,
                             "name", "skin-7");
    json_t *hist, *row, *a;
    int64_t plain, area = 0, e_plain, e_area, e_lost;
    char sql[128];
    put_geometry(s);
    plain = new_job(s, "blade", 0);
    cr_assert_eq(store_job_create(s, "blade", 0, spec, geo_hash, "gmsh", &area, err, sizeof err),
                 0, "%s", err);
    e_plain = put_eval(s, p0, 1, plain);
    e_area = put_eval(s, p1, 1, area);
    e_lost = put_eval(s, p2, 1, new_job(s, "blade", 0));

    cr_assert_eq(store_history_query(s, geo_hash, NULL, NULL, 100, &hist, err, sizeof err), 0,
                 "%s", err);
    cr_assert_eq(json_array_size(hist), 3);
    row = json_array_get(hist, 1);
    cr_assert_eq(json_integer_value(json_object_get(row, "id")), e_area);
    a = json_object_get(row, "area");
    cr_assert(json_is_object(a));
    cr_expect_eq(json_integer_value(json_object_get(a, "surface")), 7);
    cr_expect_str_eq(json_string_value(json_object_get(a, "name")), "skin-7");
    row = json_array_get(hist, 2);
    cr_assert_eq(json_integer_value(json_object_get(row, "id")), e_plain);
    cr_expect_null(json_object_get(row, "area"));
    json_decref(hist);

    /* By tag, by name, and a tag no area has. */
    cr_assert_eq(store_history_query(s, geo_hash, NULL, "7", 100, &hist, err, sizeof err), 0);
    cr_assert_eq(json_array_size(hist), 1);
    cr_expect_eq(json_integer_value(json_object_get(json_array_get(hist, 0), "id")), e_area);
    json_decref(hist);
    cr_assert_eq(store_history_query(s, geo_hash, NULL, "skin-7", 100, &hist, err, sizeof err),
                 0);
    cr_assert_eq(json_array_size(hist), 1);
    json_decref(hist);
    cr_assert_eq(store_history_query(s, geo_hash, NULL, "8", 100, &hist, err, sizeof err), 0);
    cr_expect_eq(json_array_size(hist), 0);
    json_decref(hist);

    /* A job row whose spec is not JSON: its evaluations are still listed, with no area. */
    store_close(s);
    snprintf(sql, sizeof sql, "UPDATE jobs SET spec = '{not json' WHERE id = %lld",
             (long long)area);
    raw_exec(sql);
    s = open_store();
    cr_assert_eq(store_history_query(s, geo_hash, NULL, NULL, 100, &hist, err, sizeof err), 0,
                 "%s", err);
    cr_assert_eq(json_array_size(hist), 3);
    cr_expect_eq(json_integer_value(json_object_get(json_array_get(hist, 0), "id")), e_lost);
    cr_expect_null(json_object_get(json_array_get(hist, 1), "area"));
    json_decref(hist);
    json_decref(spec);
    json_decref(p0);
    json_decref(p1);
    json_decref(p2);
    store_close(s);
}

Test(store, history_spans_jobs_and_projects)
{
    struct store *s = open_store();
    json_t *p0 = params_of(0.1, 8), *p1 = params_of(0.2, 8), *hist, *row;
    struct store_eval_new e = {0};
    struct metric_stats st;
    int64_t j1, j2, e0, e1, e_netgen;
    put_geometry(s);
    j1 = new_job(s, "turbine", 0);
    j2 = new_job(s, "bracket", 0);
    e0 = put_eval(s, p0, 1, j1);
    store_job_eval_add(s, j1, 0, 0, e0, 0, 1.0, err, sizeof(err));
    /* The second project meets the same candidate: a clone of the first project's mesh. */
    store_job_eval_add(s, j2, 0, 0, e0, 1, 3.0, err, sizeof(err));
    e1 = put_eval(s, p1, 0, j2);
    store_job_eval_add(s, j2, 1, 0, e1, 0, NAN, err, sizeof(err));
    sample_stats(&st, 0);
    e.geometry_hash = geo_hash;
    e.adapter = "netgen";
    e.mesher_version = "6.2";
    e.params = p0;
    e.status = STORE_EVAL_OK;
    e.stats = &st;
    cr_assert_eq(store_eval_put(s, &e, &e_netgen, err, sizeof(err)), 0, "%s", err);

    cr_assert_eq(store_history_query(s, geo_hash, "gmsh", NULL, 100, &hist, err, sizeof(err)), 0, "%s",
                 err);
    cr_assert_eq(json_array_size(hist), 2);
    row = json_array_get(hist, 0); /* newest first */
    cr_expect_eq(json_integer_value(json_object_get(row, "id")), e1);
    cr_expect_str_eq(json_string_value(json_object_get(row, "project")), "bracket");
    cr_expect_str_eq(json_string_value(json_object_get(row, "status")), "failed");
    row = json_array_get(hist, 1);
    cr_expect_eq(json_integer_value(json_object_get(row, "id")), e0);
    cr_expect_str_eq(json_string_value(json_object_get(row, "project")), "turbine");
    cr_expect_eq(json_integer_value(json_object_get(row, "first_job")), j1);
    cr_assert_eq(json_array_size(json_object_get(row, "jobs")), 2); /* both, ascending */
    cr_expect_eq(json_integer_value(json_array_get(json_object_get(row, "jobs"), 0)), j1);
    cr_expect_eq(json_integer_value(json_array_get(json_object_get(row, "jobs"), 1)), j2);
    cr_expect_str_eq(json_string_value(json_object_get(row, "mesher_version")), "4.11.1");
    cr_expect(json_is_object(json_object_get(row, "stats")));
    json_decref(hist);

    cr_assert_eq(store_history_query(s, geo_hash, NULL, NULL, 100, &hist, err, sizeof(err)), 0);
    cr_expect_eq(json_array_size(hist), 3);
    json_decref(hist);
    cr_assert_eq(store_history_query(s, geo_hash, NULL, NULL, 1, &hist, err, sizeof(err)), 0);
    cr_expect_eq(json_array_size(hist), 1);
    cr_expect_eq(json_integer_value(json_object_get(json_array_get(hist, 0), "id")), e_netgen);
    cr_expect(json_is_null(json_object_get(json_array_get(hist, 0), "project")));
    json_decref(hist);
    cr_expect_eq(store_history_query(s, geo_hash, NULL, NULL, 0, &hist, err, sizeof(err)),
                 STORE_EINVAL);
    json_decref(p0);
    json_decref(p1);
    store_close(s);
}

Test(store, unfinished_jobs_are_listed_after_reopen)
{
    struct store *s = open_store();
    json_t *p0 = params_of(0.1, 8), *state = json_pack("{s:i}", "generation", 1), *list, *job;
    int64_t low, high, done, cancelled, ev;
    put_geometry(s);
    low = new_job(s, "turbine", 0);
    done = new_job(s, "turbine", 0);
    high = new_job(s, "bracket", 5);
    cancelled = new_job(s, "bracket", 9);
    ev = put_eval(s, p0, 1, low);
    store_job_set_state(s, low, "running", NULL, NULL, err, sizeof(err));
    store_job_eval_add(s, low, 0, 0, ev, 0, 2.0, err, sizeof(err));
    cr_assert_eq(store_job_checkpoint(s, low, 1, state, ev, 2.0, err, sizeof(err)), 0, "%s", err);
    store_job_set_state(s, done, "done", "generations", NULL, err, sizeof(err));
    store_job_set_state(s, cancelled, "cancelled", NULL, NULL, err, sizeof(err));
    store_close(s); /* the daemon restarts */

    s = open_store();
    cr_assert_eq(store_jobs_unfinished(s, &list, err, sizeof(err)), 0, "%s", err);
    cr_assert_eq(json_array_size(list), 2);
    job = json_array_get(list, 0); /* priority first */
    cr_expect_eq(json_integer_value(json_object_get(job, "id")), high);
    cr_expect_eq(json_array_size(json_object_get(job, "evals")), 0);
    cr_expect(json_is_null(json_object_get(job, "checkpoint")));
    job = json_array_get(list, 1);
    cr_expect_eq(json_integer_value(json_object_get(job, "id")), low);
    cr_expect_str_eq(json_string_value(json_object_get(job, "state")), "running");
    cr_expect(json_equal(json_object_get(job, "checkpoint"), state));
    cr_expect_eq(json_integer_value(json_object_get(job, "generation")), 1);
    cr_expect_eq(json_array_size(json_object_get(job, "evals")), 1);
    cr_expect_eq(json_integer_value(
                     json_object_get(json_array_get(json_object_get(job, "evals"), 0), "eval_id")),
                 ev);
    cr_expect_not_null(json_object_get(job, "spec"));
    json_decref(list);
    json_decref(p0);
    json_decref(state);
    store_close(s);
}

/* ---- checkpoint history ---- */

/* History entry `seq` as a GA writes one (the store takes any object). */
static json_t *entry_of(int seq, double score)
{
    json_t *e = json_pack("{s:[f, i], s:f}", "values", seq / 10.0, seq, "score", score);
    cr_assert_not_null(e);
    return e;
}

static json_t *entries_of(int from, int to)
{
    json_t *arr = json_array();
    for (int k = from; k < to; k++)
        cr_assert_eq(json_array_append_new(arr, entry_of(k, k * 0.5)), 0);
    return arr;
}

static json_t *checkpoint_entries(struct store *s, int64_t id)
{
    json_t *job = NULL, *h;
    cr_assert_eq(store_job_get(s, id, &job, err, sizeof(err)), 0, "%s", err);
    h = json_incref(json_object_get(job, "checkpoint_history"));
    json_decref(job);
    cr_assert(json_is_array(h));
    return h;
}

/* Each checkpoint writes the job row, the entries new since the one before and the ones that
 * changed: as many rows at the hundredth checkpoint as at the first, however long the
 * history has grown, and the entries read back are the whole history in order. */
Test(store, a_checkpoint_writes_only_the_history_entries_new_or_changed_since_the_last)
{
    struct store *s = open_store();
    json_t *head = json_pack("{s:s, s:i}", "format", "a GA state", "history_length", 0);
    json_t *all = json_array(), *got;
    int64_t id, changed_seq = 3;
    put_geometry(s);
    id = new_job(s, "p", 0);
    for (int c = 0; c < 100; c++) {
        json_t *appended = entries_of(5 * c, 5 * c + 5), *changed = json_array();
        struct store_history h = {5 * c, appended, NULL, NULL};
        uint64_t before = store_changes(s);
        for (size_t k = 0; k < 5; k++)
            json_array_append(all, json_array_get(appended, k));
        if (c == 50) { /* entry 3 changes (an observation a candidate repeated) */
            json_array_append_new(changed, entry_of(3, -1));
            json_array_set_new(all, 3, entry_of(3, -1));
            h.changed = changed;
            h.changed_seq = &changed_seq;
        }
        json_object_set_new(head, "history_length", json_integer(5 * c + 5));
        cr_assert_eq(store_job_checkpoint_history(s, id, c + 1, head, &h, 0, NAN, err,
                                                  sizeof(err)),
                     0, "%s", err);
        cr_assert_eq(store_changes(s) - before, 1u + 5u + (c == 50),
                     "checkpoint %d wrote %llu rows", c,
                     (unsigned long long)(store_changes(s) - before));
        json_decref(appended);
        json_decref(changed);
    }
    got = checkpoint_entries(s, id);
    cr_expect(json_equal(got, all), "the entries read back are not the history");
    cr_expect_eq(raw_int("SELECT checkpoint_history FROM jobs"), 500);
    cr_expect_lt(raw_int("SELECT length(checkpoint) FROM jobs"), 100, "the row holds the head");
    json_decref(got);
    /* the entries come with the checkpoint to a resume too */
    cr_assert_eq(store_jobs_unfinished(s, &got, err, sizeof(err)), 0, "%s", err);
    cr_expect(json_equal(json_object_get(json_array_get(got, 0), "checkpoint_history"), all));
    json_decref(got);
    json_decref(all);
    json_decref(head);
    store_close(s);
}

/* New entries that do not start where the stored ones end (a history that shrank, or a gap)
 * and a changed entry that is not stored are refused, and nothing of that checkpoint is
 * written; rows missing from the file are corruption, not a shorter history. */
Test(store, a_history_that_shrank_or_has_a_gap_is_refused_and_writes_nothing)
{
    struct store *s = open_store();
    json_t *head = json_pack("{s:s}", "format", "a GA state"), *four = entries_of(0, 4);
    json_t *two = entries_of(4, 6), *job = NULL, *list = NULL;
    struct store_history h = {0, four, NULL, NULL};
    int64_t id, seq = 9;
    put_geometry(s);
    id = new_job(s, "p", 0);
    store_job_set_state(s, id, "running", NULL, NULL, err, sizeof(err));
    cr_assert_eq(store_job_checkpoint_history(s, id, 1, head, &h, 0, NAN, err, sizeof(err)), 0,
                 "%s", err);
    uint64_t before = store_changes(s);
    h = (struct store_history){2, two, NULL, NULL};
    cr_expect_eq(store_job_checkpoint_history(s, id, 2, head, &h, 0, NAN, err, sizeof(err)),
                 STORE_ECONFLICT);
    cr_expect(strstr(err, "shrank"), "%s", err);
    h.first = 6;
    cr_expect_eq(store_job_checkpoint_history(s, id, 2, head, &h, 0, NAN, err, sizeof(err)),
                 STORE_ECONFLICT);
    cr_expect(strstr(err, "gap"), "%s", err);
    h = (struct store_history){4, two, two, &seq};
    cr_expect_eq(store_job_checkpoint_history(s, id, 2, head, &h, 0, NAN, err, sizeof(err)),
                 STORE_EINVAL, "changed entry 9 of 4");
    cr_expect_eq(store_changes(s), before, "a refused checkpoint wrote something");
    cr_expect_eq(raw_int("SELECT generation FROM jobs"), 1);
    cr_expect_eq(raw_int("SELECT count(*) FROM job_ga_history"), 4);
    /* a checkpoint without entries keeps the stored ones */
    cr_assert_eq(store_job_checkpoint(s, id, 2, head, 0, NAN, err, sizeof(err)), 0, "%s", err);
    json_t *got = checkpoint_entries(s, id);
    cr_expect(json_equal(got, four));
    json_decref(got);
    store_close(s);

    raw_exec("DELETE FROM job_ga_history WHERE seq = 2");
    s = open_store();
    cr_expect_eq(store_job_get(s, id, &job, err, sizeof(err)), STORE_ECORRUPT);
    cr_expect(strstr(err, "checkpoint history"), "%s", err);
    cr_expect_null(job);
    /* a resume reads the other jobs, and this one with why it cannot resume */
    cr_assert_eq(store_jobs_unfinished(s, &list, err, sizeof(err)), 0, "%s", err);
    cr_assert_eq(json_array_size(list), 1);
    cr_expect(strstr(json_string_value(json_object_get(json_array_get(list, 0),
                                                       "checkpoint_error")),
                     "2 of 4 was due"),
              "%s", json_string_value(json_object_get(json_array_get(list, 0),
                                                      "checkpoint_error")));
    cr_expect_null(json_object_get(json_array_get(list, 0), "checkpoint_history"));
    json_decref(list);
    json_decref(head);
    json_decref(four);
    json_decref(two);
    store_close(s);
}

/* Schema version 6: a version-5 file keeps its checkpoints, which hold their history inline:
 * they read back unchanged with no entries apart, and the next checkpoint stores them. */
Test(store, a_version_5_file_keeps_its_checkpoints_with_the_history_inline)
{
    struct store *s = open_store();
    json_t *whole = json_pack("{s:s, s:[{s:[i], s:f}]}", "format", "a GA state", "history",
                              "values", 1, "score", 0.5);
    json_t *job = NULL, *e = entries_of(0, 3);
    int64_t id;
    put_geometry(s);
    id = new_job(s, "p", 0);
    store_close(s);
    raw_exec(UNDO_VERSION_6 "PRAGMA user_version = 5;");
    { /* a checkpoint as the version before wrote it: the whole state in the row */
        char *text = json_dumps(whole, JSON_COMPACT), sql[512];
        snprintf(sql, sizeof sql, "UPDATE jobs SET checkpoint = '%s', generation = 3", text);
        raw_exec(sql);
        free(text);
    }
    s = open_store();
    cr_expect_eq(raw_int("PRAGMA user_version"), store_schema_version());
    cr_assert_eq(store_job_get(s, id, &job, err, sizeof(err)), 0, "%s", err);
    cr_expect(json_equal(json_object_get(job, "checkpoint"), whole));
    cr_expect_eq(json_array_size(json_object_get(job, "checkpoint_history")), 0);
    json_decref(job);
    struct store_history h = {0, e, NULL, NULL};
    cr_assert_eq(store_job_checkpoint_history(s, id, 4, whole, &h, 0, NAN, err, sizeof(err)), 0,
                 "%s", err);
    json_t *got = checkpoint_entries(s, id);
    cr_expect(json_equal(got, e));
    json_decref(got);
    json_decref(e);
    json_decref(whole);
    store_close(s);
}

/* ---- transactions ---- */

Test(store, a_group_rolled_back_leaves_nothing_and_a_failed_call_inside_undoes_only_itself)
{
    struct store *s = open_store();
    json_t *p0 = params_of(0.1, 8), *list;
    int64_t job, ev;
    put_geometry(s);
    job = new_job(s, "turbine", 0);

    cr_assert_eq(store_tx_begin(s, err, sizeof(err)), 0, "%s", err);
    ev = put_eval(s, p0, 1, job);
    cr_assert_eq(store_job_eval_add(s, job, 0, 0, ev, 0, 1.0, err, sizeof(err)), 0, "%s", err);
    cr_assert_eq(store_tx_rollback(s), 0);
    cr_assert_eq(store_job_evals(s, job, &list, err, sizeof(err)), 0, "%s", err);
    cr_expect_eq(json_array_size(list), 0);
    json_decref(list);

    cr_assert_eq(store_tx_begin(s, err, sizeof(err)), 0, "%s", err);
    ev = put_eval(s, p0, 1, job);
    cr_expect_eq(store_job_eval_add(s, job, 0, 0, ev + 99, 0, 1.0, err, sizeof(err)),
                 STORE_ENOTFOUND);
    cr_assert_eq(store_job_eval_add(s, job, 0, 0, ev, 0, 1.0, err, sizeof(err)), 0, "%s", err);
    cr_assert_eq(store_tx_commit(s, err, sizeof(err)), 0, "%s", err);
    cr_expect_eq(store_tx_commit(s, err, sizeof(err)), STORE_EINVAL);
    store_close(s);
    cr_expect_eq(raw_int("SELECT count(*) FROM job_evals"), 1);
    cr_expect_eq(raw_int("SELECT count(*) FROM evaluations"), 1);
    json_decref(p0);
}

static double now_ms(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec * 1e3 + t.tv_nsec / 1e6;
}

Test(store, a_second_connection_waits_for_the_write_lock_then_proceeds)
{
    struct store *s = open_store();
    int ready[2], status;
    char c;
    pid_t pid;
    double t0;
    int64_t id;
    put_geometry(s);
    cr_assert_eq(pipe(ready), 0);
    pid = fork();
    cr_assert_neq(pid, -1);
    if (pid == 0) {
        /* The child holds BEGIN IMMEDIATE for 300 ms. */
        struct store *t = NULL;
        store_close(s);
        if (store_open(db_path, &t, err, sizeof(err)) < 0 || store_tx_begin(t, NULL, 0) < 0)
            _exit(1);
        if (write(ready[1], "x", 1) != 1)
            _exit(1);
        usleep(300 * 1000);
        _exit(store_tx_commit(t, NULL, 0) < 0 ? 1 : 0);
    }
    cr_assert_eq(read(ready[0], &c, 1), 1);
    t0 = now_ms();
    id = new_job(s, "turbine", 0);
    cr_expect_geq(now_ms() - t0, 150, "the write did not wait for the other lock holder");
    cr_expect_gt(id, 0);
    cr_assert_eq(waitpid(pid, &status, 0), pid);
    cr_expect(WIFEXITED(status) && WEXITSTATUS(status) == 0);
    close(ready[0]);
    close(ready[1]);
    store_close(s);
}

/* ---- the clone key ---- */

static const struct {
    const char *a, *b;
    int same;
} key_cases[] = {
    {"{\"a\": 1, \"b\": 2.0}", "{\"b\": 2, \"a\": 1.0}", 1},       /* order, int vs real */
    {"{\"x\": -0.0}", "{\"x\": 0}", 1},                            /* -0 is 0 */
    {"{\"x\": 1e3}", "{\"x\": 1000}", 1},                          /* integral real */
    {"{\"x\": 0.1}", "{\"x\": 0.10000000000000001}", 1},           /* the same double */
    {"{\"x\": 4611686018427387904}", "{\"x\": 4.611686018427387904e18}", 1}, /* 2^62 */
    {"{}", "{}", 1},
    {"{\"a\": 1}", "{\"a\": 2}", 0},
    {"{\"a\": 0.1}", "{\"a\": 0.30000000000000004}", 0},
    {"{\"a\": 1}", "{\"a\": 1.0000000000000002}", 0},              /* one ulp */
    {"{\"a\": 1}", "{\"b\": 1}", 0},
    {"{\"a\": 1}", "{\"a\": 1, \"b\": 0}", 0},                     /* an extra parameter */
    {"{\"x\": 1e20}", "{\"x\": 1e21}", 0},
    {"{\"ab\": 1, \"a\": 1}", "{\"a\": 1, \"b\": 1}", 0},
};

Test(clone_key, canonical_values_decide_the_key)
{
    for (size_t i = 0; i < sizeof(key_cases) / sizeof(key_cases[0]); i++) {
        json_t *a = json_loads(key_cases[i].a, 0, NULL), *b = json_loads(key_cases[i].b, 0, NULL);
        char ka[65], kb[65];
        cr_assert(a && b, "case %zu does not parse", i);
        cr_assert_eq(clone_key(geo_hash, "gmsh", "4.11.1", a, ka, err, sizeof(err)), 0, "%s",
                     err);
        cr_assert_eq(clone_key(geo_hash, "gmsh", "4.11.1", b, kb, err, sizeof(err)), 0, "%s",
                     err);
        cr_expect_eq(strlen(ka), 64);
        if (key_cases[i].same)
            cr_expect_str_eq(ka, kb, "case %zu: %s vs %s", i, key_cases[i].a, key_cases[i].b);
        else
            cr_expect_str_neq(ka, kb, "case %zu: %s vs %s", i, key_cases[i].a, key_cases[i].b);
        json_decref(a);
        json_decref(b);
    }
}

static const struct {
    const char *in, *out;
} canonical_cases[] = {
    {"{\"b\": 2.0, \"a\": -0.0, \"B\": 0.5}", "{\"B\":0.5,\"a\":0,\"b\":2}"},
    {"{\"x\": 0.1}", "{\"x\":0.10000000000000001}"},
    {"{\"x\": -1e300}", "{\"x\":-1.0000000000000001e+300}"},
    {"{\"x\": 2.5e-7}", "{\"x\":2.4999999999999999e-07}"},
    {"{\"x\": 1e20}", "{\"x\":1e+20}"},
    {"{\"q\\\"\\\\\": 1}", "{\"q\\\"\\\\\":1}"},
    {"{}", "{}"},
};

Test(clone_key, canonical_text_is_sorted_compact_and_stable)
{
    for (size_t i = 0; i < sizeof(canonical_cases) / sizeof(canonical_cases[0]); i++) {
        json_t *in = json_loads(canonical_cases[i].in, 0, NULL), *back;
        char *text, *again;
        cr_assert_not_null(in, "case %zu", i);
        text = clone_key_params_canonical(in, err, sizeof(err));
        cr_assert_not_null(text, "%s", err);
        cr_expect_str_eq(text, canonical_cases[i].out);
        back = json_loads(text, 0, NULL);
        cr_assert_not_null(back, "canonical text is not JSON: %s", text);
        again = clone_key_params_canonical(back, err, sizeof(err));
        cr_expect_str_eq(again, text);
        free(text);
        free(again);
        json_decref(in);
        json_decref(back);
    }
}

Test(clone_key, non_numbers_and_non_finite_values_are_refused)
{
    json_t *cases[] = {
        json_pack("{s:s}", "maxh", "0.1"),
        json_pack("{s:b}", "maxh", 1),
        json_pack("{s:n}", "maxh"),
    };
    char key[65];
    /* NaN and infinities cannot reach clone_key through jansson at all (json_real refuses them,
     * and so does its parser); clone_key refuses them anyway, as its contract says. */
    cr_expect_null(json_real(NAN));
    cr_expect_null(json_loads("{\"maxh\": NaN}", 0, NULL));
    cr_expect_null(json_loads("{\"maxh\": 1e999}", 0, NULL));
    for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
        cr_assert_not_null(cases[i]);
        cr_expect_eq(clone_key(geo_hash, "gmsh", "4.11.1", cases[i], key, err, sizeof(err)),
                     CLONE_KEY_EINVAL, "case %zu", i);
        cr_expect(strstr(err, "params.maxh") != NULL, "case %zu: %s", i, err);
        cr_expect_null(clone_key_params_canonical(cases[i], NULL, 0));
        json_decref(cases[i]);
    }
    cr_expect_eq(clone_key(geo_hash, "gmsh", "4.11.1", json_null(), key, err, sizeof(err)),
                 CLONE_KEY_EINVAL);
}

Test(clone_key, geometry_adapter_and_version_are_part_of_the_key)
{
    json_t *p = json_pack("{s:f}", "maxh", 0.1);
    char k[4][65];
    cr_assert_eq(clone_key(geo_hash, "gmsh", "4.11.1", p, k[0], err, sizeof(err)), 0);
    cr_assert_eq(clone_key(geo_hash, "netgen", "4.11.1", p, k[1], err, sizeof(err)), 0);
    cr_assert_eq(clone_key(geo_hash, "gmsh", "4.12.0", p, k[2], err, sizeof(err)), 0);
    cr_assert_eq(clone_key("00", "gmsh", "4.11.1", p, k[3], err, sizeof(err)), 0);
    for (int i = 0; i < 4; i++)
        for (int j = i + 1; j < 4; j++)
            cr_expect_str_neq(k[i], k[j]);
    /* Length prefixes: moving a character across a field boundary changes the key. */
    cr_assert_eq(clone_key(geo_hash, "gmsh4", ".11.1", p, k[1], err, sizeof(err)), 0);
    cr_expect_str_neq(k[0], k[1]);
    json_decref(p);
}

/* ---- schema version 4: mesh identity, the history a job learns from ---- */

Test(store, version_2_file_gains_mesh_identity_and_history_columns)
{
    struct store *s = open_store();
    json_t *job = NULL;
    int64_t id;
    put_geometry(s);
    store_close(s);
    raw_exec(UNDO_VERSION_6 "ALTER TABLE jobs DROP COLUMN started;"
             " ALTER TABLE jobs DROP COLUMN finished;"
             " ALTER TABLE jobs DROP COLUMN ga_clones;"
             " ALTER TABLE jobs DROP COLUMN observed; ALTER TABLE jobs DROP COLUMN history_before;"
             " ALTER TABLE evaluations DROP COLUMN mesh_sha256; PRAGMA user_version = 2;");
    s = open_store();
    cr_expect_eq(raw_int("PRAGMA user_version"), store_schema_version());
    cr_expect_eq(raw_int("SELECT count(*) FROM pragma_table_info('evaluations') WHERE name = "
                         "'mesh_sha256'"), 1);
    id = new_job(s, "p", 0);
    cr_assert_eq(store_job_get(s, id, &job, err, sizeof(err)), 0, "%s", err);
    cr_expect_eq(json_integer_value(json_object_get(job, "history_before")), 1);
    cr_expect_eq(json_integer_value(json_object_get(job, "observed")), 0);
    json_decref(job);
    store_close(s);
}

Test(store, mesh_sha256_is_stored_and_read_back_and_checked)
{
    struct store *s = open_store();
    struct metric_stats st;
    struct store_eval_new e = {0};
    struct store_eval got;
    json_t *p = params_of(0.5, 6), *q = params_of(0.25, 6);
    char sha[65], key[65];
    int64_t id = 0, id2;
    put_geometry(s);
    sample_stats(&st, 0);
    sha256_hex("mesh", 4, sha);
    e.geometry_hash = geo_hash;
    e.adapter = "gmsh";
    e.mesher_version = "4.11.1";
    e.params = p;
    e.status = STORE_EVAL_OK;
    e.stats = &st;
    e.mesh_ms = e.score_ms = NAN;
    e.mesh_sha256 = sha;
    cr_assert_eq(store_eval_put(s, &e, &id, err, sizeof(err)), 0, "%s", err);
    key_of(p, key);
    cr_assert_eq(store_eval_lookup(s, key, &got, err, sizeof(err)), 0, "%s", err);
    cr_expect_str_eq(got.mesh_sha256, sha);
    cr_expect_str_eq(got.clone_key, key);
    store_eval_clear(&got);
    cr_assert_eq(store_eval_get(s, id, &got, err, sizeof(err)), 0, "%s", err);
    cr_expect_str_eq(got.mesh_sha256, sha);
    cr_expect_eq(got.stats.nodes, st.nodes);
    store_eval_clear(&got);
    cr_expect_eq(store_eval_get(s, id + 100, &got, err, sizeof(err)), STORE_ENOTFOUND);
    cr_expect(strstr(err, "no such evaluation") != NULL, "%s", err);
    /* Absent is NULL, not "" */
    id2 = put_eval(s, q, 1, 0);
    cr_assert_eq(store_eval_get(s, id2, &got, err, sizeof(err)), 0, "%s", err);
    cr_expect_str_eq(got.mesh_sha256, "");
    store_eval_clear(&got);
    cr_expect_eq(raw_int("SELECT count(*) FROM evaluations WHERE mesh_sha256 IS NULL"), 1);
    /* A malformed identity is refused, naming it. */
    e.params = params_of(0.125, 6);
    e.mesh_sha256 = "ABC";
    cr_expect_eq(store_eval_put(s, &e, &id, err, sizeof(err)), STORE_EINVAL);
    cr_expect(strstr(err, "mesh sha256") != NULL, "%s", err);
    json_decref((json_t *)e.params);
    json_decref(p);
    json_decref(q);
    store_close(s);
}

struct walk {
    int64_t ids[16];
    size_t n;
    int stop_at;
};

static int walk_cb(const struct store_eval *e, void *data)
{
    struct walk *w = data;
    cr_assert_lt(w->n, 16);
    cr_expect_not_null(e->params);
    w->ids[w->n++] = e->id;
    return (int)w->n == w->stop_at ? -42 : 0;
}

Test(store, history_walk_filters_by_mesher_and_horizon_oldest_first)
{
    struct store *s = open_store();
    struct walk w = {{0}, 0, 0};
    struct metric_stats st;
    struct store_eval_new e = {0};
    json_t *job, *other = params_of(9, 1), *p[4];
    int64_t a, b, c, d, jid, other_id = 0;
    for (size_t i = 0; i < 4; i++)
        p[i] = params_of((double)i + 1, 1);
    put_geometry(s);
    a = put_eval(s, p[0], 1, 0);
    b = put_eval(s, p[1], 0, 0);
    c = put_eval(s, p[2], 1, 0);
    /* Another mesher version: never part of this history. */
    sample_stats(&st, 0);
    e.geometry_hash = geo_hash;
    e.adapter = "gmsh";
    e.mesher_version = "4.12.0";
    e.params = other;
    e.status = STORE_EVAL_OK;
    e.stats = &st;
    cr_assert_eq(store_eval_put(s, &e, &other_id, err, sizeof(err)), 0, "%s", err);
    jid = new_job(s, "p", 0);
    d = put_eval(s, p[3], 1, jid); /* after the job: past its horizon */
    cr_assert_eq(store_job_get(s, jid, &job, err, sizeof(err)), 0, "%s", err);
    cr_assert_eq(json_integer_value(json_object_get(job, "history_before")), other_id + 1);
    cr_assert_eq(store_eval_history(s, geo_hash, "gmsh", "4.11.1", other_id + 1, 100, walk_cb,
                                    &w, err, sizeof(err)),
                 0, "%s", err);
    cr_expect_eq(w.n, 3);
    cr_expect(w.ids[0] == a && w.ids[1] == b && w.ids[2] == c, "%lld %lld %lld",
              (long long)w.ids[0], (long long)w.ids[1], (long long)w.ids[2]);
    /* The newest `limit`, still oldest first. */
    memset(&w, 0, sizeof w);
    cr_assert_eq(store_eval_history(s, geo_hash, "gmsh", "4.11.1", d + 1, 2, walk_cb, &w, err,
                                    sizeof(err)),
                 0, "%s", err);
    cr_expect(w.n == 2 && w.ids[0] == c && w.ids[1] == d);
    /* The reader stops the walk with its own code. */
    memset(&w, 0, sizeof w);
    w.stop_at = 1;
    cr_expect_eq(store_eval_history(s, geo_hash, "gmsh", "4.11.1", d + 1, 100, walk_cb, &w, err,
                                    sizeof(err)),
                 -42);
    cr_expect_eq(store_eval_history(s, geo_hash, "gmsh", "4.11.1", d + 1, 0, walk_cb, &w, err,
                                    sizeof(err)),
                 STORE_EINVAL);
    /* The identical spec again: the first one's horizon, so both learn the same; another
     * spec: the store as it is now. */
    {
        json_t *j2, *spec = json_pack("{s:s, s:i}", "adapter", "gmsh", "seed", 43);
        int64_t id2 = new_job(s, "p", 0), id3 = 0;
        cr_assert_eq(store_job_get(s, id2, &j2, err, sizeof(err)), 0, "%s", err);
        cr_expect_eq(json_integer_value(json_object_get(j2, "history_before")), other_id + 1);
        json_decref(j2);
        cr_assert_eq(store_job_create(s, "p", 0, spec, geo_hash, "gmsh", &id3, err, sizeof(err)),
                     0, "%s", err);
        cr_assert_eq(store_job_get(s, id3, &j2, err, sizeof(err)), 0, "%s", err);
        cr_expect_eq(json_integer_value(json_object_get(j2, "history_before")), d + 1);
        json_decref(j2);
        json_decref(spec);
    }
    cr_assert_eq(store_job_set_observed(s, jid, 3, err, sizeof(err)), 0, "%s", err);
    json_decref(job);
    cr_assert_eq(store_job_summary(s, jid, &job, err, sizeof(err)), 0, "%s", err);
    cr_expect_eq(json_integer_value(json_object_get(job, "observed")), 3);
    cr_expect_eq(store_job_set_observed(s, jid + 100, 3, err, sizeof(err)), STORE_ENOTFOUND);
    json_decref(job);
    json_decref(other);
    for (size_t i = 0; i < 4; i++)
        json_decref(p[i]);
    store_close(s);
}

/* ---- error paths: accidents are replaced, a full disk loses nothing ---- */

static int64_t put_eval_as(struct store *s, const json_t *params, int ok, const char *reason,
                           int replace)
{
    struct metric_stats st;
    struct store_eval_new e = {0};
    int64_t id = 0;
    sample_stats(&st, 0.5);
    e.geometry_hash = geo_hash;
    e.adapter = "gmsh";
    e.mesher_version = "4.11.1";
    e.params = params;
    e.status = ok ? STORE_EVAL_OK : STORE_EVAL_FAILED;
    e.stats = ok ? &st : NULL;
    e.reason = reason;
    e.mesh_ms = 3;
    e.score_ms = 1;
    e.replace_failure = replace;
    cr_assert_eq(store_eval_put(s, &e, &id, err, sizeof(err)), 0, "%s", err);
    return id;
}

Test(store, a_failure_is_replaced_in_place_only_when_asked_and_a_success_never)
{
    struct store *s = open_store();
    json_t *params = params_of(0.02, 6);
    struct store_eval e;
    char key[65];
    int64_t id, job;
    put_geometry(s);
    job = new_job(s, "p", 0);
    key_of(params, key);
    id = put_eval_as(s, params, 0, "cannot write the mesh: No space left on device", 0);
    cr_assert_eq(store_job_eval_add(s, job, 0, 1, id, 0, NAN, err, sizeof(err)), 0, "%s", err);
    /* Without replace_failure the first writer wins, as before. */
    cr_expect_eq(put_eval_as(s, params, 1, NULL, 0), id);
    cr_assert_eq(store_eval_lookup(s, key, &e, err, sizeof(err)), 0, "%s", err);
    cr_expect_eq(e.status, STORE_EVAL_FAILED);
    store_eval_clear(&e);
    /* With it the failure becomes the new result under the same id: the trajectory row that
     * named the accident names the fact now. */
    cr_expect_eq(put_eval_as(s, params, 1, NULL, 1), id);
    cr_assert_eq(store_eval_lookup(s, key, &e, err, sizeof(err)), 0, "%s", err);
    cr_expect_eq(e.status, STORE_EVAL_OK);
    cr_expect_null(e.reason);
    cr_expect_float_eq(e.stats.area, 1.0 / 3.0 + 0.5, 1e-15);
    store_eval_clear(&e);
    /* A success is never replaced, by a failure or by another success. */
    cr_expect_eq(put_eval_as(s, params, 0, "mesher crashed: SIGSEGV", 1), id);
    cr_assert_eq(store_eval_lookup(s, key, &e, err, sizeof(err)), 0, "%s", err);
    cr_expect_eq(e.status, STORE_EVAL_OK);
    store_eval_clear(&e);
    cr_expect_eq(raw_int("SELECT count(*) FROM evaluations"), 1);
    cr_expect_eq(raw_int("SELECT count(*) FROM job_evals WHERE eval_id IN (SELECT id FROM"
                         " evaluations WHERE status = 'ok')"),
                 1);
    json_decref(params);
    store_close(s);
}

Test(store, write_probe_succeeds_on_a_job_and_names_a_missing_one)
{
    struct store *s = open_store();
    int64_t job;
    put_geometry(s);
    job = new_job(s, "p", 0);
    cr_expect_eq(store_write_probe(s, job, err, sizeof(err)), 0, "%s", err);
    cr_expect_eq(store_write_probe(s, job + 100, err, sizeof(err)), STORE_ENOTFOUND);
    cr_expect(strstr(err, "no such job") != NULL, "%s", err);
    store_close(s);
}

static long file_size(const char *suffix)
{
    char p[160];
    struct stat st;
    snprintf(p, sizeof(p), "%s%s", db_path, suffix);
    return stat(p, &st) == 0 ? (long)st.st_size : 0;
}

/* A full disk, as RLIMIT_FSIZE makes one for this process (criterion runs each test in its own
 * process): no file of the store may grow. Writes fail with a message, nothing committed is
 * lost, reads go on, and the same store writes again once there is room. */
Test(store, a_full_disk_fails_writes_keeps_reads_and_loses_nothing)
{
    struct store *s = open_store();
    json_t *params = params_of(0.03, 5), *job_json = NULL;
    struct rlimit lim, old;
    static char big[1 << 20];
    char big_hash[65];
    struct store_eval e;
    char key[65];
    int64_t job, id;
    long limit;
    int rc;

    put_geometry(s);
    job = new_job(s, "p", 0);
    id = put_eval_as(s, params, 1, NULL, 0);
    cr_assert_eq(store_job_eval_add(s, job, 0, 1, id, 0, 1.5, err, sizeof(err)), 0, "%s", err);
    key_of(params, key);

    memset(big, 'x', sizeof big);
    sha256_hex(big, sizeof big, big_hash);
    signal(SIGXFSZ, SIG_IGN); /* a write past the limit then fails with EFBIG instead */
    limit = file_size("") > file_size("-wal") ? file_size("") : file_size("-wal");
    cr_assert_eq(getrlimit(RLIMIT_FSIZE, &old), 0);
    lim = old;
    lim.rlim_cur = (rlim_t)limit + 4096;
    cr_assert_eq(setrlimit(RLIMIT_FSIZE, &lim), 0, "%s", strerror(errno));

    rc = store_geometry_put(s, big_hash, "geo", big, sizeof big, err, sizeof(err));
    cr_expect_lt(rc, 0, "a megabyte past the limit was written");
    cr_expect(strlen(err) > 0);
    /* Reads still work while writes fail, and see everything committed. */
    cr_expect_eq(store_eval_lookup(s, key, &e, err, sizeof(err)), 0, "%s", err);
    cr_expect_eq(e.id, id);
    store_eval_clear(&e);
    cr_expect_eq(store_job_summary(s, job, &job_json, err, sizeof(err)), 0, "%s", err);
    cr_expect_eq(json_integer_value(json_object_get(job_json, "evaluations")), 1);
    json_decref(job_json);
    {
        char *content = NULL;
        size_t len = 0;
        cr_expect_eq(store_geometry_get(s, big_hash, &content, &len, NULL, err, sizeof(err)),
                     STORE_ENOTFOUND, "the failed write left a row behind");
        free(content);
    }

    cr_assert_eq(setrlimit(RLIMIT_FSIZE, &old), 0);
    /* Room again: the same connection writes (no transaction was left open), and the file is
     * whole. */
    cr_expect_eq(store_geometry_put(s, big_hash, "geo", big, sizeof big, err, sizeof(err)), 0,
                 "%s", err);
    cr_expect_eq(store_write_probe(s, job, err, sizeof(err)), 0, "%s", err);
    store_close(s);
    cr_expect_eq(raw_int("SELECT count(*) FROM evaluations"), 1);
    cr_expect_eq(raw_int("SELECT count(*) FROM geometries"), 2);
    cr_expect_eq(raw_int("SELECT count(*) FROM pragma_integrity_check WHERE"
                         " integrity_check <> 'ok'"),
                 0);
    json_decref(params);
}

/* A bind SQLite refuses (here a value over the connection's length limit) fails the call: it
 * must not leave the parameter NULL and write a row other than the one asked for. */
Test(store, a_refused_bind_fails_the_write_instead_of_storing_null)
{
    struct store *s = open_store();
    static char reason[1000];
    json_t *job = NULL;
    int64_t id;
    int rc;

    put_geometry(s);
    id = new_job(s, "p", 0);
    memset(reason, 'r', sizeof reason - 1);
    sqlite3_limit(s->db, SQLITE_LIMIT_LENGTH, 700); /* the row fits, the reason does not */
    rc = store_job_set_state(s, id, "failed", "environment", reason, err, sizeof(err));
    cr_expect_eq(rc, STORE_ETOOBIG, "rc %d (%s)", rc, err);
    cr_expect(strstr(err, "set job state") != NULL, "%s", err);
    sqlite3_limit(s->db, SQLITE_LIMIT_LENGTH, STORE_VALUE_MAX);

    cr_assert_eq(store_job_summary(s, id, &job, err, sizeof(err)), 0, "%s", err);
    cr_expect_str_eq(json_string_value(json_object_get(job, "state")), "queued",
                     "the refused write changed the job");
    cr_expect(json_is_null(json_object_get(job, "error")));
    json_decref(job);
    cr_expect_eq(store_job_set_state(s, id, "failed", "environment", reason, err, sizeof(err)),
                 0, "%s", err);
    store_close(s);
}

/* Schema version 5: a version-4 file gains the columns, and a job records when it first ran,
 * when it ended and its GA's clones as of its checkpoint. */
Test(store, a_job_records_when_it_ran_and_its_ga_clones)
{
    struct store *s = open_store();
    json_t *job = NULL, *state;
    int64_t id;
    put_geometry(s);
    id = new_job(s, "p", 0);
    store_close(s);
    raw_exec(UNDO_VERSION_6 "ALTER TABLE jobs DROP COLUMN started;"
             " ALTER TABLE jobs DROP COLUMN finished;"
             " ALTER TABLE jobs DROP COLUMN ga_clones; PRAGMA user_version = 4;");
    s = open_store();
    cr_expect_eq(raw_int("PRAGMA user_version"), store_schema_version());
    cr_assert_eq(store_job_summary(s, id, &job, err, sizeof(err)), 0, "%s", err);
    cr_expect(json_is_null(json_object_get(job, "started")));
    cr_expect(json_is_null(json_object_get(job, "finished")));
    json_decref(job);

    cr_assert_eq(store_job_set_state(s, id, "running", NULL, NULL, err, sizeof(err)), 0, "%s", err);
    state = json_pack("{s:i, s:s}", "clones", 7, "note", "a GA state");
    cr_assert_eq(store_job_checkpoint(s, id, 1, state, 0, NAN, err, sizeof(err)), 0, "%s", err);
    json_decref(state);
    cr_assert_eq(store_job_summary(s, id, &job, err, sizeof(err)), 0, "%s", err);
    cr_expect(json_is_string(json_object_get(job, "started")));
    cr_expect(json_is_null(json_object_get(job, "finished")));
    cr_expect_eq(json_integer_value(json_object_get(job, "ga_clones")), 7);
    json_decref(job);

    /* Running again after a restart keeps the first start; the end is recorded once. */
    cr_assert_eq(raw_int("SELECT count(*) FROM jobs WHERE started IS NOT NULL"), 1);
    raw_exec("UPDATE jobs SET started = '2020-01-01T00:00:00.000Z'");
    cr_assert_eq(store_job_set_state(s, id, "running", NULL, NULL, err, sizeof(err)), 0, "%s", err);
    cr_assert_eq(store_job_set_state(s, id, "done", "max_iterations", NULL, err, sizeof(err)), 0);
    cr_assert_eq(store_job_summary(s, id, &job, err, sizeof(err)), 0, "%s", err);
    cr_expect_str_eq(json_string_value(json_object_get(job, "started")),
                     "2020-01-01T00:00:00.000Z");
    cr_expect(json_is_string(json_object_get(job, "finished")));
    json_decref(job);
    store_close(s);
}
