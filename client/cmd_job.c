/* cmd_job.c: the job commands of `meshtune` — submit, status, list, cancel, result. Each
 * builds one request from its arguments, prints the answer for people (or raw with --json),
 * and returns the exit status of client/client.h. */
#include "client.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "../mesh/msh.h"
#include "../pictures/area_map.h"
#include "../util/io.h"

/* ---- submit ---- */

int cmd_submit(int argc, char **argv)
{
    struct client_submit a;
    struct rpc_client c;
    json_t *result = NULL, *g;
    int rc;

    if (client_wants_help(argc, argv)) {
        client_submit_usage(stdout);
        return EXIT_OK;
    }
    if ((rc = client_submit_args(argc, argv, &a)) != EXIT_OK)
        return rc;
    if (!(g = client_geometry_from_file("submit", a.geometry, a.format)) ||
        (a.geometry_dir && client_geometry_add_dir("submit", g, a.geometry, a.geometry_dir))) {
        json_decref(g);
        client_submit_free(&a);
        return EXIT_FILE;
    }
    json_object_set_new(a.params, "geometry", g);
    if ((rc = client_connect("submit", &a.o, &c)) != EXIT_OK)
        goto out;
    if (client_submit_needs_recommended(a.params)) {
        json_t *ads = NULL;
        rc = client_call("submit", &c, "adapters.list", NULL, &ads);
        if (rc == EXIT_OK)
            rc = client_submit_recommended("submit", a.params, ads);
        json_decref(ads);
        if (rc != EXIT_OK)
            goto close;
    }
    rc = client_call("submit", &c, "job.submit", json_incref(a.params), &result);
    if (rc == EXIT_OK) {
        long long job = (long long)json_integer_value(json_object_get(result, "job"));
        if (a.o.json)
            client_print_json(result);
        else
            printf("job %lld %s\n", job, json_string_value(json_object_get(result, "state")));
        fflush(stdout);
        if (a.watch)
            rc = client_watch("submit", &c, job, a.o.json);
    }
close:
    rpc_client_close(&c);
out:
    json_decref(result);
    client_submit_free(&a);
    return rc;
}

/* ---- status, list, cancel ---- */

/* A sweep job's sweep, in one line ("" for none). */
static void sweep_line(const json_t *sweep, char *buf, size_t len)
{
    const json_t *ex = json_object_get(sweep, "extrude"), *rv = json_object_get(sweep, "revolve");
    char a[3][32], b[3][32], n[32];
    size_t used;
    buf[0] = '\0';
    if (!json_is_object(sweep))
        return;
    if (json_is_array(ex)) {
        for (int i = 0; i < 3; i++)
            client_num(a[i], sizeof a[i], json_array_get(ex, (size_t)i));
        used = (size_t)snprintf(buf, len, "sweep: extrude by (%s, %s, %s)", a[0], a[1], a[2]);
    } else {
        for (int i = 0; i < 3; i++) {
            client_num(a[i], sizeof a[i], json_array_get(json_object_get(rv, "axis"), (size_t)i));
            client_num(b[i], sizeof b[i], json_array_get(json_object_get(rv, "point"), (size_t)i));
        }
        used = (size_t)snprintf(buf, len, "sweep: revolve %s deg about (%s, %s, %s) through "
                                "(%s, %s, %s)", client_num(n, sizeof n, json_object_get(rv, "angle")),
                                a[0], a[1], a[2], b[0], b[1], b[2]);
    }
    if (used < len)
        snprintf(buf + used, len - used, json_is_integer(json_object_get(sweep, "layers"))
                 ? " in %s layers" : " in layers of %s",
                 client_num(n, sizeof n, json_is_integer(json_object_get(sweep, "layers"))
                                             ? json_object_get(sweep, "layers")
                                             : json_object_get(sweep, "layer_size")));
}

/* `study`: a study's progress line (client_study_progress), or "" for the GA's. */
static void print_job(const json_t *r, const char *study)
{
    char line[512], b[32];
    const json_t *p = json_object_get(r, "progress");
    printf("job %" JSON_INTEGER_FORMAT "  %s  project %s  adapter %s  priority %"
           JSON_INTEGER_FORMAT "\n",
           json_integer_value(json_object_get(r, "job")),
           json_string_value(json_object_get(r, "state")),
           json_string_value(json_object_get(r, "project")),
           json_string_value(json_object_get(r, "adapter")),
           json_integer_value(json_object_get(r, "priority")));
    /* A paused job waits for its writes to work again (a full disk): say why first. */
    if (json_is_string(json_object_get(r, "paused_reason")))
        printf("  paused: %s (it resumes by itself once writes work again)\n",
               json_string_value(json_object_get(r, "paused_reason")));
    if (*study)
        snprintf(line, sizeof line, "%s", study);
    else
        client_format_progress(line, sizeof line, p);
    printf("  %s\n", line);
    printf("  default score %s", client_num(b, sizeof b, json_object_get(p, "default_score")));
    if (json_integer_value(json_object_get(p, "observed")) > 0)
        printf("  learnt from %" JSON_INTEGER_FORMAT " stored evaluations",
               json_integer_value(json_object_get(p, "observed")));
    if (json_is_string(json_object_get(r, "stop_reason")))
        printf("  stopped: %s", json_string_value(json_object_get(r, "stop_reason")));
    printf("\n");
    if (json_is_string(json_object_get(r, "error")))
        printf("  error: %s\n", json_string_value(json_object_get(r, "error")));
    sweep_line(json_object_get(json_object_get(r, "spec"), "sweep"), line, sizeof line);
    if (line[0])
        printf("  %s (%s)\n", line,
               !strcmp(json_string_value(json_object_get(
                           json_object_get(json_object_get(r, "spec"), "sweep"), "score")) ?: "",
                       "volume")
                   ? "the GA scores the swept volume"
                   : "the result's volume; the GA scores the section");
}

static void print_job_table(const json_t *jobs)
{
    size_t i;
    json_t *j;
    char b[32], m[32];
    printf("%-6s %-10s %-16s %-8s %10s %7s  %s\n", "JOB", "STATE", "PROJECT", "ADAPTER", "BEST",
           "MESHES", "CREATED");
    json_array_foreach(jobs, i, j)
        printf("%-6" JSON_INTEGER_FORMAT " %-10s %-16s %-8s %10s %7s  %s\n",
               json_integer_value(json_object_get(j, "job")),
               json_string_value(json_object_get(j, "state")),
               json_string_value(json_object_get(j, "project")),
               json_string_value(json_object_get(j, "adapter")),
               client_num(b, sizeof b, json_object_get(j, "best_score")),
               client_num(m, sizeof m, json_object_get(j, "meshes")),
               json_string_value(json_object_get(j, "created_at")) ?: "-");
}

int cmd_status(int argc, char **argv)
{
    static const char usage[] =
        "meshtune status [JOB] [--connect ADDR] [--token-file FILE] [--json]";
    struct client_opts o = {0};
    struct rpc_client c;
    json_t *r = NULL;
    long long job;
    int rc;

    if (client_wants_help(argc, argv)) {
        printf("usage: %s\n  without JOB: the daemon's queued and running jobs\n"
               CLIENT_CONNECT_HELP, usage);
        return EXIT_OK;
    }
    if (client_parse_job_args("status", argc, argv, &o, &job, 0, usage) < 0)
        return EXIT_USAGE;
    if ((rc = client_connect("status", &o, &c)) != EXIT_OK)
        return rc;
    if (job) {
        rc = client_call("status", &c, "job.get", json_pack("{s:I}", "job", (json_int_t)job), &r);
        char study[512] = "";
        if (rc == EXIT_OK && !o.json)
            rc = client_study_progress("status", &c, r, study, sizeof study);
        if (rc == EXIT_OK)
            o.json ? client_print_json(r) : print_job(r, study);
    } else {
        json_t *all = json_array();
        static const char *const states[] = {"running", "queued"};
        for (int s = 0; s < 2 && rc == EXIT_OK; s++) {
            rc = client_call("status", &c, "job.list", json_pack("{s:s}", "state", states[s]),
                             &r);
            if (rc == EXIT_OK)
                json_array_extend(all, json_object_get(r, "jobs"));
            json_decref(r);
            r = NULL;
        }
        if (rc == EXIT_OK) {
            if (o.json) {
                json_t *wrap = json_pack("{s:O}", "jobs", all);
                client_print_json(wrap);
                json_decref(wrap);
            } else if (json_array_size(all) == 0) {
                printf("no queued or running jobs\n");
            } else {
                print_job_table(all);
            }
        }
        json_decref(all);
    }
    json_decref(r);
    rpc_client_close(&c);
    return rc;
}

int cmd_list(int argc, char **argv)
{
    static const char usage[] =
        "meshtune list [--project P] [--state queued|running|done|failed|cancelled] "
        "[--connect ADDR] [--token-file FILE] [--json]";
    struct client_opts o = {0};
    json_t *params = json_object(), *r = NULL;
    int rc = EXIT_USAGE;

    if (client_wants_help(argc, argv)) {
        printf("usage: %s\n" CLIENT_CONNECT_HELP, usage);
        rc = EXIT_OK;
        goto out;
    }
    for (int i = 1; i < argc; i++) {
        const char *v;
        int k;
        if ((k = client_common_opt("list", argc, argv, &i, &o)) < 0)
            goto out;
        if (k)
            continue;
        if (client_opt_is(argv[i], "--project") || client_opt_is(argv[i], "--state")) {
            const char *key = argv[i][2] == 'p' ? "project" : "state";
            if (!(v = client_opt_value("list", argc, argv, &i)))
                goto out;
            json_object_set_new(params, key, json_string(v));
        } else {
            fprintf(stderr, "meshtune list: unexpected '%s'\nusage: %s\n", argv[i], usage);
            goto out;
        }
    }
    rc = client_connect_call("list", &o, "job.list", json_incref(params), &r);
    if (rc == EXIT_OK)
        o.json ? client_print_json(r) : print_job_table(json_object_get(r, "jobs"));
out:
    json_decref(params);
    json_decref(r);
    return rc;
}

int cmd_cancel(int argc, char **argv)
{
    static const char usage[] =
        "meshtune cancel JOB [--connect ADDR] [--token-file FILE] [--json]";
    struct client_opts o = {0};
    json_t *r = NULL;
    long long job;
    int rc;

    if (client_wants_help(argc, argv)) {
        printf("usage: %s\n" CLIENT_CONNECT_HELP, usage);
        return EXIT_OK;
    }
    if (client_parse_job_args("cancel", argc, argv, &o, &job, 1, usage) < 0)
        return EXIT_USAGE;
    rc = client_connect_call("cancel", &o, "job.cancel",
                             json_pack("{s:I}", "job", (json_int_t)job), &r);
    if (rc == EXIT_OK) {
        if (o.json)
            client_print_json(r);
        else
            printf("job %lld %s\n", job, json_string_value(json_object_get(r, "state")));
    }
    json_decref(r);
    return rc;
}

/* ---- result ---- */

/* The rows of the side-by-side breakdown after its weighted terms: label, key, sub-key (NULL
 * for a plain number). */
static const struct {
    const char *label, *key, *sub;
} breakdown_rows[] = {
    {"elements", "elements", NULL},
    {"  quads", "quads", NULL},
    {"  triangles", "triangles", NULL},
    {"  inverted", "inverted", NULL},
    {"nodes", "nodes", NULL},
    {"aspect ratio mean", "aspect_ratio", "mean"},
    {"aspect ratio dev", "aspect_ratio", "dev"},
    {"corner angle excess mean", "corner_angle_excess", "mean"},
    {"corner angle excess dev", "corner_angle_excess", "dev"},
    {"parallel deviation mean", "parallel_deviation", "mean"},
    {"parallel deviation dev", "parallel_deviation", "dev"},
};

/* Unweighted terms, for a breakdown stored before the daemon listed its weighted "terms". */
static const char *const plain_terms[] = {"element_quality", "pattern", "element_count",
                                          "triangle", "oversize", "invalid"};

static const json_t *row_value(const json_t *breakdown, size_t i)
{
    const json_t *v = json_object_get(breakdown, breakdown_rows[i].key);
    return breakdown_rows[i].sub ? json_object_get(v, breakdown_rows[i].sub) : v;
}

/* The entry of breakdown.terms with this label, or NULL. */
static const json_t *term_by_label(const json_t *breakdown, const char *label)
{
    const json_t *t;
    size_t i;
    char l[64];
    json_array_foreach(json_object_get(breakdown, "terms"), i, t)
        if (!strcmp(client_term_label(l, sizeof l, t), label))
            return t;
    return NULL;
}

/* One row per weighted term of either breakdown (best's order, then any only the default
 * has): "  pattern x3" and the two contributions, which add up to the totals above them. */
static void print_term_rows(const json_t *db, const json_t *bb)
{
    const json_t *lists[2] = {bb, db}, *t;
    char label[64], row[80], a[32], b[32];
    size_t i;
    for (int k = 0; k < 2; k++)
        json_array_foreach(json_object_get(lists[k], "terms"), i, t) {
            client_term_label(label, sizeof label, t);
            if (k == 1 && term_by_label(bb, label))
                continue; /* listed with best's */
            snprintf(row, sizeof row, "  %s x%s", label,
                     client_num(a, sizeof a, json_object_get(t, "weight")));
            printf("%-26s %12s %12s\n", row,
                   client_num(a, sizeof a,
                              json_object_get(term_by_label(db, label), "contribution")),
                   client_num(b, sizeof b,
                              json_object_get(term_by_label(bb, label), "contribution")));
        }
}

/* An area job's result: one row per area, its score next to its default's, then the model's
 * total and the assembled mesh's conformity. */
static void print_area_result(const json_t *r)
{
    const json_t *t = json_object_get(r, "areas"), *row, *c = json_object_get(t, "conformity");
    char a[32], b[32], d[32];
    size_t i;
    printf("job %" JSON_INTEGER_FORMAT "  %s", json_integer_value(json_object_get(r, "job")),
           json_string_value(json_object_get(r, "state")));
    if (json_is_string(json_object_get(r, "stop_reason")))
        printf(" (%s)", json_string_value(json_object_get(r, "stop_reason")));
    printf("  areas %zu  meshes %s  failures %s\n\n", json_array_size(json_object_get(t, "areas")),
           client_num(a, sizeof a, json_object_get(r, "meshes")),
           client_num(b, sizeof b, json_object_get(r, "failures")));
    printf("%-8s %-16s %6s %-10s %10s %10s %8s\n", "surface", "name", "job", "state", "default",
           "best", "area");
    json_array_foreach(json_object_get(t, "areas"), i, row)
        printf("%-8" JSON_INTEGER_FORMAT " %-16s %6" JSON_INTEGER_FORMAT " %-10s %10s %10s %8s\n",
               json_integer_value(json_object_get(row, "surface")),
               json_string_value(json_object_get(row, "name")) ?: "",
               json_integer_value(json_object_get(row, "job")),
               json_string_value(json_object_get(row, "state")) ?: "?",
               client_num(a, sizeof a, json_object_get(row, "default_score")),
               client_num(b, sizeof b, json_object_get(row, "score")),
               client_num(d, sizeof d, json_object_get(row, "area")));
    printf("\nmodel total (area-weighted mean)  default %s  best %s\n",
           client_num(a, sizeof a, json_object_get(t, "default_total")),
           client_num(b, sizeof b, json_object_get(t, "total")));
    if (json_is_object(c))
        printf("assembled mesh: %s nodes, %s elements, %" JSON_INTEGER_FORMAT " duplicate nodes, "
               "%" JSON_INTEGER_FORMAT " open edges on shared curves, %" JSON_INTEGER_FORMAT
               " edges of three elements\n",
               client_num(a, sizeof a, json_object_get(c, "nodes")),
               client_num(b, sizeof b, json_object_get(c, "elements")),
               json_integer_value(json_object_get(c, "duplicate_nodes")),
               json_integer_value(json_object_get(c, "open_shared")),
               json_integer_value(json_object_get(c, "edges_over_two")));
    /* The parameters some areas set differently from others, one column each: what the
     * areas needed of their own (the rest is every area's). */
    json_t *varying = json_array(), *first = json_object_get(
                                         json_array_get(json_object_get(t, "areas"), 0), "params");
    const char *key;
    json_t *v;
    json_object_foreach(first, key, v) {
        json_array_foreach(json_object_get(t, "areas"), i, row)
            if (!json_equal(json_object_get(json_object_get(row, "params"), key), v)) {
                json_array_append_new(varying, json_string(key));
                break;
            }
    }
    if (json_array_size(varying)) {
        size_t k;
        printf("\nparameters that differ between areas:\n%-16s", "name");
        json_array_foreach(varying, k, v)
            printf(" %14.14s", json_string_value(v) + (strncmp(json_string_value(v), "Mesh.",
                                                               5) ? 0 : 5));
        printf("\n");
        json_array_foreach(json_object_get(t, "areas"), i, row) {
            printf("%-16s", json_string_value(json_object_get(row, "name")) ?: "");
            json_array_foreach(varying, k, v)
                printf(" %14s", client_num(a, sizeof a, json_object_get(json_object_get(
                                                            row, "params"),
                                                        json_string_value(v))));
            printf("\n");
        }
    }
    json_decref(varying);
    printf("(each area's breakdown: meshtune result AREA_JOB)\n");
}

/* --area-map OUT.svg: the assembled mesh (the answer's "mesh", MSH) shaded by area score. */
static int write_area_map(const char *path, const json_t *r)
{
    const json_t *content = json_object_get(json_object_get(r, "mesh"), "content"), *row;
    const json_t *list = json_object_get(json_object_get(r, "areas"), "areas");
    struct area_map_area *areas = calloc(json_array_size(list) + 1, sizeof *areas);
    struct mesh m;
    char err[512], title[128];
    size_t i;
    FILE *f = NULL;
    int rc = EXIT_DAEMON;

    mesh_init(&m);
    if (!areas || !json_is_string(content) ||
        msh_read_buffer(json_string_value(content), json_string_length(content), "mesh", &m,
                        err, sizeof err) != 0) {
        fprintf(stderr, "meshtune result: --area-map: the daemon sent no assembled mesh\n");
        goto out;
    }
    json_array_foreach(list, i, row) {
        areas[i].surface = (int)json_integer_value(json_object_get(row, "surface"));
        areas[i].name = json_string_value(json_object_get(row, "name"));
        areas[i].score = json_is_number(json_object_get(row, "score"))
                             ? json_number_value(json_object_get(row, "score"))
                             : NAN;
    }
    snprintf(title, sizeof title, "job %" JSON_INTEGER_FORMAT ": %zu areas, total %.4g",
             json_integer_value(json_object_get(r, "job")), json_array_size(list),
             json_number_value(json_object_get(json_object_get(r, "areas"), "total")));
    if (!(f = fopen(path, "w"))) {
        fprintf(stderr, "meshtune result: %s: %s\n", path, strerror(errno));
        rc = EXIT_FILE;
        goto out;
    }
    if (area_map_write(f, title, &m, areas, json_array_size(list), 3, err, sizeof err) != 0 ||
        fclose(f) != 0) {
        f = NULL;
        fprintf(stderr, "meshtune result: %s: %s\n", path, err);
        rc = EXIT_FILE;
        goto out;
    }
    f = NULL;
    rc = EXIT_OK;
out:
    if (f)
        fclose(f);
    mesh_free(&m);
    free(areas);
    return rc;
}

/* A sweep job's "volume": the volume metric of its best mesh swept (mesh/metric_volume.h). */
static void print_volume(const json_t *r)
{
    static const struct {
        const char *key, *label;
    } tests[] = {{"scaled_jacobian", "scaled Jacobian"},
                 {"aspect_ratio", "aspect ratio"},
                 {"corner_angle_excess", "corner angle excess (deg)"},
                 {"parallel_deviation", "parallel deviation (deg)"},
                 {"warping", "warping factor"}};
    const json_t *v = json_object_get(r, "volume");
    char a[32], b[32], c[32], d[32];
    if (!json_object_get(r, "volume"))
        return;
    if (!json_is_object(v)) {
        printf("\nswept volume: %s\n",
               json_string_value(json_object_get(r, "volume_note")) ?: "not available");
        return;
    }
    printf("\nswept volume of the best mesh: %s hexahedra, %s wedges, %s inverted; volume %s\n",
           client_num(a, sizeof a, json_object_get(v, "hexahedra")),
           client_num(b, sizeof b, json_object_get(v, "wedges")),
           client_num(c, sizeof c, json_object_get(v, "inverted")),
           client_num(d, sizeof d, json_object_get(v, "volume")));
    printf("  %-26s %12s %12s\n", "", "mean", "dev");
    for (size_t i = 0; i < sizeof tests / sizeof tests[0]; i++) {
        const json_t *t = json_object_get(v, tests[i].key);
        printf("  %-26s %12s %12s\n", tests[i].label,
               client_num(a, sizeof a, json_object_get(t, "mean")),
               client_num(b, sizeof b, json_object_get(t, "dev")));
    }
    printf("  %-26s %12s\n", "min scaled Jacobian",
           client_num(a, sizeof a, json_object_get(v, "scaled_jacobian_min")));
    /* A job that scores the volume has the volume's statistics in its breakdown. */
    printf("  %-26s %12s   (the volume metric alone; the GA scored %s)\n", "volume total",
           client_num(a, sizeof a, json_object_get(v, "total")),
           json_object_get(json_object_get(json_object_get(r, "best"), "breakdown"), "volume")
               ? "the volume"
               : "the section");
}

static void print_result(const json_t *r)
{
    if (json_is_object(json_object_get(r, "areas"))) {
        print_area_result(r);
        return;
    }
    const json_t *best = json_object_get(r, "best"), *def = json_object_get(r, "default");
    const json_t *bb = json_object_get(best, "breakdown"), *db = json_object_get(def, "breakdown");
    char a[32], b[32];
    const char *key;
    json_t *v;

    printf("job %" JSON_INTEGER_FORMAT "  %s", json_integer_value(json_object_get(r, "job")),
           json_string_value(json_object_get(r, "state")));
    if (json_is_string(json_object_get(r, "stop_reason")))
        printf(" (%s)", json_string_value(json_object_get(r, "stop_reason")));
    printf("  generations %s", client_num(a, sizeof a, json_object_get(r, "generations")));
    printf("  meshes %s", client_num(a, sizeof a, json_object_get(r, "meshes")));
    printf("  clones %s", client_num(a, sizeof a, json_object_get(r, "clones")));
    printf("  failures %s\n\n", client_num(a, sizeof a, json_object_get(r, "failures")));
    printf("%-26s %12s %12s\n", "", "default", "best");
    printf("%-26s %12s %12s\n", "total score", client_num(a, sizeof a, json_object_get(db, "total")),
           client_num(b, sizeof b, json_object_get(bb, "total")));
    if (json_is_array(json_object_get(bb, "terms")) || json_is_array(json_object_get(db, "terms")))
        print_term_rows(db, bb);
    else
        for (size_t i = 0; i < sizeof plain_terms / sizeof plain_terms[0]; i++)
            printf("  %-24s %12s %12s\n", plain_terms[i],
                   client_num(a, sizeof a, json_object_get(db, plain_terms[i])),
                   client_num(b, sizeof b, json_object_get(bb, plain_terms[i])));
    for (size_t i = 0; i < sizeof breakdown_rows / sizeof breakdown_rows[0]; i++)
        printf("%-26s %12s %12s\n", breakdown_rows[i].label, client_num(a, sizeof a, row_value(db, i)),
               client_num(b, sizeof b, row_value(bb, i)));
    if (json_is_true(json_object_get(def, "failed")))
        printf("(the default mesh failed: %s)\n",
               json_string_value(json_object_get(def, "reason")) ?: "no reason given");
    printf("\nbest parameters:\n");
    json_object_foreach((json_t *)json_object_get(best, "params"), key, v) {
        const json_t *dv = json_object_get(json_object_get(def, "params"), key);
        int tuned = json_object_get(json_object_get(best, "variables"), key) != NULL;
        printf("  %-34s %12s", key, client_num(a, sizeof a, v));
        if (dv && !json_equal(dv, v))
            printf("   (default %s)", client_num(b, sizeof b, dv));
        printf("%s\n", tuned ? "" : "   fixed");
    }
    print_volume(r);
}

/* The mesh format a file name asks for: "msh" or "vtu" by its extension (any case), or NULL
 * after a message naming the option and the extension. */
static const char *mesh_format_of(const char *opt, const char *path)
{
    const char *slash = strrchr(path, '/'), *dot = strrchr(path, '.');
    if (dot && (!slash || dot > slash)) {
        if (!strcasecmp(dot, ".msh"))
            return "msh";
        if (!strcasecmp(dot, ".vtu"))
            return "vtu";
    }
    fprintf(stderr, "meshtune result: %s %s: the file name must end in .msh (MSH 4.1) or .vtu "
            "(VTK XML, for ParaView)\n", opt, path);
    return NULL;
}

/* Writes r[field].content to path. A mesh the daemon does not have is reported with the
 * daemon's note (field + "_note"). */
static int write_mesh(const char *path, const json_t *r, const char *field)
{
    const json_t *content = json_object_get(json_object_get(r, field), "content");
    char note_key[64];
    int rc;
    if (!json_is_string(content)) {
        snprintf(note_key, sizeof note_key, "%s_note", field);
        const char *note = json_string_value(json_object_get(r, note_key));
        fprintf(stderr, "meshtune result: the daemon sent no %s%s%s\n",
                strcmp(field, "mesh") ? "default mesh" : "mesh", note ? ": " : "",
                note ? note : "");
        return EXIT_DAEMON;
    }
    if ((rc = io_write_file(path, json_string_value(content), json_string_length(content),
                            O_TRUNC, 0666)) < 0) {
        fprintf(stderr, "meshtune result: %s: %s\n", path, strerror(-rc));
        return EXIT_FILE;
    }
    return EXIT_OK;
}

/* `meshtune result JOB --mesh OUT --evaluation SEQ`: job.mesh of the trajectory's row SEQ
 * (as `meshtune plot` and job.trajectory number them), written to OUT. */
static int result_evaluation(struct rpc_client *c, const struct client_opts *o, long long job,
                             long long seq, const char *path, const char *fmt)
{
    json_t *r = NULL;
    char g[32], sc[32];
    int rc = client_call("result", c, "job.mesh",
                         json_pack("{s:I, s:I, s:s}", "job", (json_int_t)job, "seq",
                                   (json_int_t)seq, "format", fmt),
                         &r);
    if (rc == EXIT_OK)
        rc = write_mesh(path, r, "mesh");
    if (rc == EXIT_OK && o->json) {
        json_object_del(r, "mesh"); /* written to the file, not the terminal */
        client_print_json(r);
    } else if (rc == EXIT_OK) {
        printf("job %lld evaluation %lld (generation %s, score %s, %s): mesh written to %s\n",
               job, seq, client_num(g, sizeof g, json_object_get(r, "generation")),
               client_num(sc, sizeof sc, json_object_get(r, "score")),
               !strcmp(json_string_value(json_object_get(r, "source")) ?: "", "stored")
                   ? "stored"
                   : "meshed again",
               path);
    }
    json_decref(r);
    return rc;
}

int cmd_result(int argc, char **argv)
{
    static const char usage[] =
        "meshtune result JOB [--mesh OUT.msh|OUT.vtu [--evaluation SEQ]]\n"
        "          [--default-mesh OUT.msh|OUT.vtu] [--area-map OUT.svg]\n"
        "          [--connect ADDR] [--token-file FILE] [--json]";
    struct client_opts o = {0};
    struct rpc_client c;
    json_t *r = NULL;
    const char *mesh = NULL, *dmesh = NULL, *mesh_fmt = NULL, *dmesh_fmt = NULL, *eval = NULL;
    const char *area_map = NULL;
    char **rest = calloc((size_t)argc + 1, sizeof *rest), *end;
    int n = 0, rc;
    long long job, seq = -1;

    if (client_wants_help(argc, argv)) {
        printf("usage: %s\n  prints the default mesh's score next to the best one and the best "
               "parameters;\n  --mesh writes the best mesh, --default-mesh the mesher-default one, as MSH 4.1 "
               "(.msh)\n  or VTK XML (.vtu) by the file's extension; with --evaluation, --mesh writes "
               "the mesh of\n  the job's evaluation SEQ (its `meshtune plot` / job.trajectory seq), "
               "meshed again\n  when the daemon does not store it; an area job prints its areas' table, and\n"
               "  --area-map draws the assembled model shaded by area score, the worst marked\n"
               "  exit 5 if the job failed "
               "or was cancelled\n" CLIENT_CONNECT_HELP, usage);
        free(rest);
        return EXIT_OK;
    }
    for (int i = 0; i < argc; i++) {
        if (i > 0 && client_opt_is(argv[i], "--mesh")) {
            if (!(mesh = client_opt_value("result", argc, argv, &i)) ||
                !(mesh_fmt = mesh_format_of("--mesh", mesh))) {
                free(rest);
                return EXIT_USAGE;
            }
        } else if (i > 0 && client_opt_is(argv[i], "--default-mesh")) {
            if (!(dmesh = client_opt_value("result", argc, argv, &i)) ||
                !(dmesh_fmt = mesh_format_of("--default-mesh", dmesh))) {
                free(rest);
                return EXIT_USAGE;
            }
        } else if (i > 0 && client_opt_is(argv[i], "--area-map")) {
            if (!(area_map = client_opt_value("result", argc, argv, &i))) {
                free(rest);
                return EXIT_USAGE;
            }
        } else if (i > 0 && client_opt_is(argv[i], "--evaluation")) {
            if (!(eval = client_opt_value("result", argc, argv, &i))) {
                free(rest);
                return EXIT_USAGE;
            }
            errno = 0;
            seq = strtoll(eval, &end, 10);
            if (errno || end == eval || *end || seq < 0) {
                fprintf(stderr, "meshtune result: --evaluation %s: expected a seq (0, 1, ... as "
                        "`meshtune plot` numbers the job's evaluations)\n", eval);
                free(rest);
                return EXIT_USAGE;
            }
        } else {
            rest[n++] = argv[i];
        }
    }
    if (area_map && mesh && strcmp(mesh_fmt, "msh") != 0) {
        fprintf(stderr, "meshtune result: --area-map reads the assembled mesh as MSH: give "
                "--mesh OUT.msh, or no --mesh\nusage: %s\n", usage);
        free(rest);
        return EXIT_USAGE;
    }
    if (eval && (!mesh || dmesh)) {
        fprintf(stderr, "meshtune result: --evaluation names the evaluation whose mesh --mesh "
                "writes: give --mesh OUT and no --default-mesh\nusage: %s\n", usage);
        free(rest);
        return EXIT_USAGE;
    }
    rc = client_parse_job_args("result", n, rest, &o, &job, 1, usage);
    free(rest);
    if (rc < 0)
        return EXIT_USAGE;
    if ((rc = client_connect("result", &o, &c)) != EXIT_OK)
        return rc;
    if (eval) {
        rc = result_evaluation(&c, &o, job, seq, mesh, mesh_fmt);
        rpc_client_close(&c);
        return rc;
    }
    json_t *params = json_pack("{s:I}", "job", (json_int_t)job);
    if (mesh || area_map)
        json_object_set_new(params, "mesh", json_string(mesh ? mesh_fmt : "msh"));
    if (dmesh)
        json_object_set_new(params, "default_mesh", json_string(dmesh_fmt));
    rc = client_call("result", &c, "job.result", params, &r);
    if (rc == EXIT_OK) {
        const char *state = json_string_value(json_object_get(r, "state"));
        int drc = EXIT_OK;
        if (mesh)
            rc = write_mesh(mesh, r, "mesh");
        if (area_map && rc == EXIT_OK)
            rc = write_area_map(area_map, r);
        if (dmesh)
            drc = write_mesh(dmesh, r, "default_mesh");
        if (o.json) {
            json_object_del(r, "mesh"); /* written to the files, not the terminal */
            json_object_del(r, "default_mesh");
            client_print_json(r);
        } else {
            print_result(r);
            if (mesh && rc == EXIT_OK)
                printf("\nbest mesh written to %s\n", mesh);
            if (dmesh && drc == EXIT_OK)
                printf("%sdefault mesh written to %s\n", mesh && rc == EXIT_OK ? "" : "\n",
                       dmesh);
        }
        if (rc == EXIT_OK)
            rc = drc;
        if (rc == EXIT_OK && state && (!strcmp(state, "failed") || !strcmp(state, "cancelled")))
            rc = EXIT_JOB;
    } else if (rc == EXIT_DAEMON) {
        /* no result yet: a failed or cancelled job is the job's failure, not the daemon's */
        json_t *g = NULL;
        struct rpc_error e;
        if (rpc_client_call(&c, "job.get", json_pack("{s:I}", "job", (json_int_t)job), &g, &e) ==
            0) {
            const char *state = json_string_value(json_object_get(g, "state"));
            if (state && (!strcmp(state, "failed") || !strcmp(state, "cancelled")))
                rc = EXIT_JOB;
        }
        json_decref(g);
    }
    json_decref(r);
    rpc_client_close(&c);
    return rc;
}
