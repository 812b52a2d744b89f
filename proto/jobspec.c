/* jobspec.c: job.submit params → the normalized job spec (proto/jobspec.h). Every refusal
 * names the field as a dotted path from "params" and says what was wrong; the order of the
 * checks puts cheap field checks before the geometry, which may be megabytes. The parts have
 * files of their own (jobspec_int.h); this one holds the whole spec and its metric settings. */
#include "jobspec.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../adapters/geo_bundle.h"
#include "../adapters/geo_check.h"
#include "../mesh/metric.h"
#include "../mesh/metric_json.h"
#include "jobspec_int.h"

/* ---- metric settings ---- */

/* params.metric (borrowed, NULL = defaults) → *ms and the spec's "metric" (new reference), or
 * NULL with *e set. */
static json_t *metric_normalize(const json_t *given, struct metric_settings *ms,
                                struct rpc_error *e)
{
    char msg[RPC_MESSAGE_MAX];
    json_t *out;

    metric_settings_default(ms);
    if (given && !json_is_null(given) &&
        metric_settings_from_json(given, ms, msg, sizeof msg) < 0) {
        char field[RPC_FIELD_MAX];
        size_t n = strcspn(msg, ":");
        rpc_field_path(field, sizeof field, "params.%.*s", (int)(n < 100 ? n : 100), msg);
        rpc_error_set(e, RPC_INVALID_PARAMS, field, "params.%s", msg);
        return NULL;
    }
    /* The paper's oversize penalty (section 5.2.2) by default: without a limit, eq. (3)
     * rewards coarsening without bound. A job with a size and no max_edge gets 1.5 S, written
     * out in the resolved spec; "max_edge": null turns it off. */
    if (ms->size > 0 && !(json_is_object(given) && json_object_get(given, "max_edge")))
        ms->max_edge = METRIC_MAX_EDGE_RELATIVE * ms->size;
    if (!(out = metric_settings_to_json(ms)))
        rpc_error_set(e, RPC_INTERNAL_ERROR, NULL, "out of memory");
    return out;
}

/* ---- the script check ---- */

/* A geometry of the format the adapter's description names as "script_check" is a script:
 * refused here, before it is stored, when it has effects outside the model
 * (adapters/geo_check.h; adapters/PROTOCOL.md, "Security of .geo"). The worker's sandbox, not
 * this check, is what keeps a script inside the model; the check gives the clear message. */
static int script_check(const json_t *desc, const char *adapter, const json_t *geo,
                        const struct jobspec *js, struct rpc_error *e)
{
    const json_t *check = json_object_get(desc, "script_check");
    const char *format = json_string_value(json_object_get(geo, "format"));
    int bundle = json_array_size(json_object_get(geo, "files")) > 0;
    char err[1024];
    if ((!check || json_is_null(check)) && bundle)
        return rpc_error_set(e, RPC_INVALID_PARAMS, "params.geometry.files",
                             "params.geometry.files: the %s adapter reads one file, not a "
                             "bundle", adapter);
    if (!check || json_is_null(check) || !format)
        return 0;
    if (!json_is_string(check) || strcmp(json_string_value(check), "geo") != 0)
        return rpc_error_set(e, RPC_INTERNAL_ERROR, NULL, "adapter %s: unknown script check "
                             "in its description", adapter);
    if (strcmp(format, "geo") != 0)
        return 0;
    if (bundle) {
        /* Every script of the bundle, each naming only the bundle's files. */
        struct geo_bundle_file files[GEO_BUNDLE_MAX_FILES + 1];
        long n = geo_bundle_unpack(js->geometry, js->geometry_len, files,
                                   GEO_BUNDLE_MAX_FILES + 1);
        if (n < 1)
            return rpc_error_set(e, RPC_INTERNAL_ERROR, NULL, "the bundle could not be read "
                                 "back");
        if (geo_bundle_check(files, (size_t)n, err, sizeof err) != 0)
            return rpc_error_set(e, RPC_INVALID_GEOMETRY, "params.geometry",
                                 "params.geometry: %s", err);
        return 0;
    }
    if (geo_check((const char *)js->geometry, js->geometry_len, err, sizeof err) != 0)
        return rpc_error_set(e, RPC_INVALID_GEOMETRY, "params.geometry", "params.geometry: %s",
                             err);
    return 0;
}

/* ---- the whole spec ---- */

static const char *const submit_fields[] = {"project", "geometry", "adapter", "variables",
                                            "fixed", "ga", "metric", "seed", "priority",
                                            "warm_start", "starts", "sweep", NULL};

/* warm_start: earlier jobs whose best seeds generation 1. Only its shape is checked here;
 * whether the jobs exist and fit is the daemon's to say (it has the store). */
static json_t *warm_start_normalize(const json_t *list, struct rpc_error *e)
{
    json_t *out, *v;
    size_t i, k;

    if (!list || json_is_null(list))
        return json_array();
    if (!json_is_array(list) || json_array_size(list) > JOBSPEC_MAX_WARM_START) {
        rpc_error_set(e, RPC_INVALID_PARAMS, "params.warm_start", "params.warm_start: "
                      "expected an array of at most %d job ids", JOBSPEC_MAX_WARM_START);
        return NULL;
    }
    json_array_foreach(list, i, v) {
        char field[RPC_FIELD_MAX];
        rpc_field_path(field, sizeof field, "params.warm_start[%zu]", i);
        if (!json_is_integer(v) || json_integer_value(v) < 1 ||
            json_integer_value(v) > JOBSPEC_MAX_SEED) {
            rpc_error_set(e, RPC_INVALID_PARAMS, field, "%s: expected a job id (a positive "
                          "integer)", field);
            return NULL;
        }
        for (k = 0; k < i; k++)
            if (json_integer_value(json_array_get(list, k)) == json_integer_value(v)) {
                rpc_error_set(e, RPC_INVALID_PARAMS, field, "%s: job %" JSON_INTEGER_FORMAT
                              " is already listed at [%zu]", field, json_integer_value(v), k);
                return NULL;
            }
    }
    out = json_deep_copy(list);
    if (!out)
        rpc_error_set(e, RPC_INTERNAL_ERROR, NULL, "out of memory");
    return out;
}

static int project_ok(const char *s)
{
    size_t n = strlen(s);
    if (n < 1 || n > 64)
        return 0;
    for (size_t i = 0; i < n; i++) {
        char c = s[i];
        if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
              c == '.' || c == '_' || c == '-'))
            return 0;
    }
    return 1;
}

static void adapter_names(const json_t *adapters, char *buf, size_t len)
{
    const char *key;
    json_t *v;
    size_t used = 0;
    buf[0] = '\0';
    json_object_foreach((json_t *)adapters, key, v)
        rpc_list_add(buf, len, &used, key);
}

int jobspec_validate(const json_t *params_in, const json_t *adapters,
                     const struct jobspec_limits *limits, struct jobspec *out,
                     struct rpc_error *e)
{
    const json_t *params, *desc, *geometry, *list;
    const char *project = "default", *adapter = "gmsh", *version;
    struct metric_settings ms;
    struct jobspec_space space = {0};
    struct jobspec js = {0};
    json_t *vars = NULL, *fixed = NULL, *ga = NULL, *metric = NULL, *geo = NULL, *warm = NULL;
    json_t *sweep = NULL, *starts = NULL;
    json_int_t seed = 0, priority = 0;
    int rc = -1;

    if (rpc_params_object(params_in, &params, e) < 0 ||
        rpc_check_fields(params, "params", submit_fields, e) < 0 ||
        rpc_get_string(params, "params", "project", RPC_OPTIONAL, &project, e) < 0 ||
        rpc_get_string(params, "params", "adapter", RPC_OPTIONAL, &adapter, e) < 0 ||
        rpc_get_int(params, "params", "seed", RPC_OPTIONAL, 0, JOBSPEC_MAX_SEED, &seed, e) < 0 ||
        rpc_get_int(params, "params", "priority", RPC_OPTIONAL, -100, 100, &priority, e) < 0 ||
        rpc_get_object(params, "params", "geometry", RPC_REQUIRED, &geometry, e) < 0)
        return -1;
    if (!project_ok(project))
        return rpc_error_set(e, RPC_INVALID_PARAMS, "params.project", "params.project: expected "
                             "1..64 characters of A-Z a-z 0-9 . _ -");
    if (!(desc = json_object_get(adapters, adapter))) {
        char names[256];
        adapter_names(adapters, names, sizeof names);
        return rpc_error_set(e, RPC_UNKNOWN_ADAPTER, "params.adapter", "params.adapter: unknown "
                             "adapter '%.64s' (%s)", adapter, names);
    }
    if (jobspec_space_read(&space, adapter, desc, e) < 0)
        return -1;

    /* metric first: a relative fixed value needs its size */
    if (!(metric = metric_normalize(json_object_get(params, "metric"), &ms, e)))
        goto out;

    list = json_object_get(params, "variables");
    if (list && !json_is_null(list))
        vars = jobspec_variables_normalize(&space, list, "params.variables", e);
    else
        vars = jobspec_variables_recommended(&space, desc, e);
    if (!vars)
        goto out;
    if (jobspec_variables_sizes(&space, vars, list && !json_is_null(list), ms.size, e) < 0)
        goto out;
    list = json_object_get(params, "fixed");
    fixed = jobspec_fixed_normalize(&space, json_is_null(list) ? NULL : list, vars, ms.size, e);
    if (!fixed)
        goto out;
    list = json_object_get(params, "ga");
    if (!(ga = jobspec_ga_normalize(json_is_null(list) ? NULL : list, e)))
        goto out;
    if (!(warm = warm_start_normalize(json_object_get(params, "warm_start"), e)))
        goto out;
    if (!(starts = jobspec_starts_normalize(&space, json_object_get(params, "starts"), desc,
                                            json_string_value(json_object_get(ga, "preset")),
                                            ms.size, e)))
        goto out;
    list = json_object_get(params, "sweep");
    if (list && !json_is_null(list) && !(sweep = jobspec_sweep_normalize(list, ms.size, e)))
        goto out;
    if (jobspec_geometry(geometry, "params.geometry", json_object_get(desc, "formats"), limits,
                         &geo, &js, e) < 0 ||
        script_check(desc, adapter, geo, &js, e) < 0) {
        jobspec_free(&js);
        goto out;
    }

    version = json_string_value(json_object_get(desc, "version"));
    js.spec = json_pack("{s:s, s:s, s:o, s:O, s:O, s:O, s:O, s:O, s:I, s:I, s:O, s:O}",
                        "project", project, "adapter", adapter, "mesher_version",
                        version ? json_string(version) : json_null(), "geometry", geo,
                        "variables", vars, "fixed", fixed, "ga", ga, "metric", metric, "seed",
                        seed, "priority", priority, "warm_start", warm, "starts", starts);
    if (!js.spec || (sweep && json_object_set(js.spec, "sweep", sweep) < 0)) {
        jobspec_free(&js);
        goto oom;
    }
    *out = js;
    rc = 0;
    goto out;
oom:
    rpc_error_set(e, RPC_INTERNAL_ERROR, NULL, "out of memory");
out:
    json_decref(sweep);
    json_decref(starts);
    json_decref(warm);
    json_decref(geo);
    json_decref(ga);
    json_decref(fixed);
    json_decref(vars);
    json_decref(metric);
    jobspec_space_release(&space);
    return rc;
}

void jobspec_free(struct jobspec *js)
{
    json_decref(js->spec);
    free(js->geometry);
    free(js->geometry_path);
    memset(js, 0, sizeof *js);
}

