/* methods_history.c: history.query — every stored evaluation of one geometry with one
 * adapter, scored under the caller's metric settings, best first (methods_int.h). */
#include "methods_int.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../mesh/metric_json.h"
#include "../util/sha256.h"
#include "config.h"
#include "store.h"

static int cmp_score(const void *a, const void *b)
{
    double x = json_number_value(json_object_get(*(json_t *const *)a, "score"));
    double y = json_number_value(json_object_get(*(json_t *const *)b, "score"));
    int fx = !json_is_number(json_object_get(*(json_t *const *)a, "score"));
    int fy = !json_is_number(json_object_get(*(json_t *const *)b, "score"));
    if (fx != fy)
        return fx - fy; /* failures last */
    return (x > y) - (x < y);
}

/* params.area, an area's surface tag (an integer) or its name, as the store's filter text in
 * buf: 1 when given, 0 when absent, -1 with e set when it is neither. */
static int area_param(const json_t *p, char *buf, size_t len, struct rpc_error *e)
{
    const json_t *a = json_object_get(p, "area");
    if (!a)
        return 0;
    if (json_is_integer(a) && json_integer_value(a) >= 1) {
        snprintf(buf, len, "%" JSON_INTEGER_FORMAT, json_integer_value(a));
        return 1;
    }
    if (json_is_string(a) && json_string_length(a) > 0 && json_string_length(a) < len &&
        !memchr(json_string_value(a), 0, json_string_length(a))) {
        memcpy(buf, json_string_value(a), json_string_length(a) + 1);
        return 1;
    }
    return rpc_error_set(e, RPC_INVALID_PARAMS, "params.area",
                         "params.area: expected a surface tag (an integer >= 1) or an area name "
                         "(1..%zu characters)",
                         len - 1);
}

static int m_history_query(struct methods *m, struct conn *c, const json_t *p, json_t **res,
                           struct rpc_error *e)
{
    static const char *const known[] = {"geometry", "adapter", "metric", "limit",
                                        "order",    "area",    NULL};
    static const char *const orders[] = {"score", "time", NULL};
    struct metric_settings ms;
    const char *adapter = "gmsh";
    const json_t *metric = NULL;
    json_t *g = json_object_get(p, "geometry"), *arr = NULL, *out, *row;
    json_int_t limit = 100;
    int order = 0;
    char hash[65], err[512] = "", area[64];
    const char *area_filter = NULL;
    size_t i, n;
    json_t **rows;
    int rc;
    (void)c;
    if (rpc_check_fields(p, "params", known, e) < 0 ||
        rpc_get_string(p, "params", "adapter", RPC_OPTIONAL, &adapter, e) < 0 ||
        rpc_get_object(p, "params", "metric", RPC_OPTIONAL, &metric, e) < 0 ||
        rpc_get_int(p, "params", "limit", RPC_OPTIONAL, 1, 10000, &limit, e) < 0 ||
        rpc_get_enum(p, "params", "order", RPC_OPTIONAL, orders, &order, e) < 0)
        return -1;
    if (methods_check_name(adapter, "params.adapter", e) < 0)
        return -1;
    if ((rc = area_param(p, area, sizeof area, e)) < 0)
        return -1;
    if (rc > 0)
        area_filter = area;
    metric_settings_default(&ms);
    if (metric && metric_settings_from_json(metric, &ms, err, sizeof err) != 0)
        return rpc_error_set(e, RPC_INVALID_PARAMS, NULL, "params.%s", err);
    if (sha256_is_hex(json_string_value(g))) {
        memcpy(hash, json_string_value(g), 65);
    } else if (json_is_object(g)) {
        const char *const *dirs = (const char *const *)m->cfg->geometry_dirs;
        struct jobspec_limits lim = {m->cfg->limits.max_geometry, dirs, m->cfg->ngeometry_dirs};
        struct jobspec js = {0};
        json_t *norm = NULL;
        if (jobspec_geometry(g, "params.geometry", NULL, &lim, &norm, &js, e) < 0)
            return -1;
        json_decref(norm);
        sha256_hex(js.geometry, js.geometry_len, hash);
        jobspec_free(&js);
    } else {
        return rpc_error_set(e, RPC_INVALID_PARAMS, "params.geometry",
                             "params.geometry: expected a sha256 (64 lowercase hex digits) or a "
                             "geometry object");
    }
    /* Best first means best of everything stored (the newest STORE_LIST_MAX), re-scored under
     * this request's metric, then cut to `limit`: the store cannot order by a score it does
     * not know. Newest first is the store's own order. */
    if (store_history_query(m->store, hash, adapter, area_filter,
                            order == 0 ? STORE_LIST_MAX : (int)limit, &arr, err, sizeof err) != 0)
        return methods_store_error(e, "reading the history", err);
    n = json_array_size(arr);
    rows = calloc(n ? n : 1, sizeof(*rows));
    out = json_array();
    if (!rows || !out)
        goto oom;
    json_array_foreach(arr, i, row) {
        static const struct methods_field fields[] = {
            {"params", "params"},       {"mesher_version", "mesher_version"},
            {"status", "status"},       {"reason", "reason"},
            {"stats", "stats"},         {"created_at", "created"},
            {"jobs", "jobs"},           {"first_job", "first_job"},
            {NULL, NULL}};
        struct metric_stats st;
        struct metric_score sc;
        json_t *o = json_object(), *score;
        rows[i] = o;
        if (!o || methods_copy_fields(o, row, fields) < 0)
            goto oom;
        if (json_is_object(json_object_get(row, "stats")) &&
            metric_stats_from_json(json_object_get(row, "stats"), &st, err, sizeof err) == 0) {
            metric_score(&st, &ms, &sc);
            score = methods_num_or_null(sc.total);
        } else {
            score = json_null();
        }
        if (json_object_set_new(o, "score", score) < 0 ||
            (json_object_get(row, "area") &&
             json_object_set(o, "area", json_object_get(row, "area")) < 0))
            goto oom;
    }
    if (order == 0)
        qsort(rows, n, sizeof(*rows), cmp_score);
    for (i = 0; i < n; i++) {
        json_t *o = rows[i];
        rows[i] = NULL;
        if (i >= (size_t)limit)
            json_decref(o);
        else if (json_array_append_new(out, o) < 0)
            goto oom;
    }
    free(rows);
    json_decref(arr);
    *res = json_pack("{s:s, s:s, s:I, s:o}", "geometry", hash, "adapter", adapter, "count",
                     (json_int_t)json_array_size(out), "evaluations", out);
    return *res ? 0 : methods_oom(e);
oom:
    for (i = 0; rows && i < n; i++)
        json_decref(rows[i]);
    free(rows);
    json_decref(out);
    json_decref(arr);
    return methods_oom(e);
}

const struct method methods_history_table[] = {
    {.name = "history.query", .fn = m_history_query},
    {.name = NULL},
};
