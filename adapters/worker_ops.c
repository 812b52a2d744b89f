/* worker_ops.c: the protocol's requests (adapters/PROTOCOL.md) — describe, mesh (inspect:
 * worker_inspect.c) — from one request line to its answer: validation of what was asked, then
 * the geometry cache and the evaluation do the work.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <jansson.h>

#include "../util/base64.h"
#include "../mesh/metric.h"
#include "../mesh/metric_json.h"
#include "../mesh/sweep_json.h"
#include "../util/sha256.h"
#include "../util/io.h"
#include "../util/utf8.h"
#include "adapter.h"
#include "space.h"
#include "worker_int.h"


json_t *worker_failed_cause(const json_t *id, const char *cause, const char *reason)
{
    /* A mesher's reason may quote the geometry's own bytes, or be cut inside a UTF-8
     * character: scrubbed, so the failure is never lost to an unencodable string. */
    char *text = strdup(reason ? reason : "");
    json_t *a;
    if (!text)
        return NULL;
    utf8_scrub(text);
    a = json_pack("{s:s, s:s, s:s}", "status", "failed", "reason", text, "cause", cause);
    free(text);
    if (a && id)
        json_object_set(a, "id", (json_t *)id);
    return a;
}

/* A refusal of the request itself (bad JSON, a parameter out of range): a fact about what was
 * asked, so the daemon may keep it like any other result of these parameters. */
json_t *worker_failed(const json_t *id, const char *reason)
{
    return worker_failed_cause(id, CAUSE_PARAMETERS, reason);
}
/* ---- requests ---- */

/* Whether the (possibly operator-narrowed) space takes every value of start design `start`.
 * A relative length is checked for its form only: its range depends on the job's S, which
 * the daemon checks at submission. */
static int start_fits(const struct space *sp, const json_t *start)
{
    const char *name;
    json_t *v;
    char why[256];
    if (!json_is_object(start))
        return 0;
    json_object_foreach((json_t *)start, name, v) {
        const struct adapter_param *p = space_find(sp, name);
        const json_t *r = json_object_get(v, "relative");
        double x;
        if (!p)
            return 0;
        if (json_is_object(v) ? !p->relative || json_object_size(v) != 1 || !json_is_number(r) ||
                                    !(json_number_value(r) > 0)
                              : space_value(p, v, 0, &x, why, sizeof why) != 0)
            return 0;
    }
    return 1;
}

/* The adapter's start designs the space takes (new reference), or NULL when it has none:
 * a start naming a parameter the space lacks, or a value it refuses, is left out and the
 * others kept. */
static json_t *describe_starts(const struct worker *w)
{
    json_t *starts = adapter_ops.starts ? json_loads(adapter_ops.starts, 0, NULL) : NULL;
    size_t i;
    if (!json_is_array(starts)) {
        json_decref(starts);
        return NULL;
    }
    for (i = 0; i < json_array_size(starts);) {
        if (start_fits(&w->space, json_array_get(starts, i)))
            i++;
        else
            json_array_remove(starts, i);
    }
    return starts;
}

static json_t *op_describe(struct worker *w)
{
    char version[128] = "";
    adapter_ops.version(version, sizeof version);
    json_t *params = json_array();
    for (size_t i = 0; params && i < w->space.n; i++)
        json_array_append_new(params, space_param_to_json(&w->space.params[i]));
    json_t *d = json_pack("{s:s, s:s, s:s, s:i, s:o, s:{s:I, s:I, s:I}}", "status", "ok",
                          "adapter", adapter_ops.name, "version", version, "protocol",
                          WORKER_PROTOCOL_VERSION, "parameters", params, "limits", "timeout_ms",
                          (json_int_t)w->timeout_ms, "memory_limit",
                          (json_int_t)w->memory_limit, "max_line", (json_int_t)w->max_line);
    /* What the adapter reads and which script check applies: the daemon learns both from
     * here, nowhere else (adapters/PROTOCOL.md, "describe"). */
    json_t *formats = json_array();
    for (const char *const *f = adapter_ops.formats(); formats && f && *f; f++)
        json_array_append_new(formats, json_string(*f));
    const char *check = adapter_ops.script_check ? adapter_ops.script_check() : NULL;
    if (!d || !formats || json_object_set_new(d, "formats", formats) != 0 ||
        json_object_set_new(d, "script_check", check ? json_string(check) : json_null()) != 0) {
        json_decref(d);
        return NULL;
    }
    if (adapter_ops.recommended) {
        json_t *rec = json_loads(adapter_ops.recommended, 0, NULL);
        if (json_is_array(rec)) {
            /* Only variables of the (possibly operator-narrowed) space are recommended. */
            size_t i;
            for (i = 0; i < json_array_size(rec);) {
                const char *n = json_string_value(json_object_get(json_array_get(rec, i), "name"));
                if (n && space_find(&w->space, n))
                    i++;
                else
                    json_array_remove(rec, i);
            }
            json_object_set(d, "recommended", rec);
        }
        json_decref(rec);
    }
    json_t *starts = describe_starts(w);
    if (starts && json_object_set_new(d, "starts", starts) != 0) {
        json_decref(d);
        return NULL;
    }
    return d;
}

/* The request's geometry ({path, sha256?, content_base64?}, rewritten in place to name the
 * shipped copy when there is one): NULL with *path and *sha set, or the failed answer. */
json_t *worker_request_geometry(struct worker *w, json_t *geo, const json_t *id,
                                const char **path, const char **sha)
{
    char err[1536];
    *path = json_string_value(json_object_get(geo, "path"));
    json_t *jsha = json_object_get(geo, "sha256");
    *sha = json_string_value(jsha);
    json_t *jcontent = json_object_get(geo, "content_base64");
    if (!json_is_object(geo) || !*path || !**path)
        return worker_failed(id, "geometry: expected {\"path\": ..., \"sha256\": ...}");
    if (jsha && (!*sha || !sha256_is_hex(*sha)))
        return worker_failed(id, "geometry.sha256: expected 64 lowercase hex digits");
    if (jcontent && (!json_is_string(jcontent) || !*sha))
        return worker_failed(id, "geometry.content_base64: expected a base64 string, with "
                      "geometry.sha256");
    /* Shipped geometry: store it (first time) and mesh the local copy from now on. The
     * request is rewritten to name the copy, so everything below reads as for a local file. */
    char shipped[PATH_MAX];
    int use_shipped = 0;
    if (jcontent) {
        if (geometry_receive(w, *path, *sha, json_string_value(jcontent),
                             json_string_length(jcontent), shipped, sizeof shipped, err,
                             sizeof err) != 0)
            return worker_failed_cause(id, CAUSE_GEOMETRY, err);
        use_shipped = 1;
    } else if (*sha) {
        use_shipped = shipped_path(w, *sha, *path, shipped, sizeof shipped) == 0 &&
                      access(shipped, F_OK) == 0;
    }
    if (use_shipped) {
        if (json_object_set_new(geo, "path", json_string(shipped)) != 0)
            return worker_failed(id, "worker out of memory");
        json_object_del(geo, "content_base64"); /* done with it: free the bytes now */
        *path = json_string_value(json_object_get(geo, "path"));
    }
    return NULL;
}

static json_t *op_mesh(struct worker *w, json_t *req, const json_t *id)
{
    char err[1536];
    const char *path, *sha;
    json_t *bad_geometry = worker_request_geometry(w, json_object_get(req, "geometry"), id,
                                                   &path, &sha);
    if (bad_geometry)
        return bad_geometry;

    /* Metric settings first: a relative size resolves against metric.size. */
    struct metric_settings settings;
    metric_settings_default(&settings);
    json_t *jm = json_object_get(req, "metric");
    if (jm && !json_is_object(jm))
        return worker_failed(id, "metric: expected an object");
    json_t *metric = jm ? json_deep_copy(jm) : json_object();
    double size = json_number_value(json_object_get(metric, "size"));
    json_t *rel = json_object_get(json_object_get(metric, "max_edge"), "relative");
    if (rel) {
        if (!json_is_number(rel) || !(size > 0)) {
            json_decref(metric);
            return worker_failed(id, "metric.max_edge: {\"relative\": r} needs a number r and "
                          "metric.size");
        }
        json_object_set_new(metric, "max_edge", json_real(json_number_value(rel) * size));
    }
    int mrc = metric_settings_from_json(metric, &settings, err, sizeof err);
    json_decref(metric);
    if (mrc != 0)
        return worker_failed(id, err);
    /* A sweep job that scores the volume: the section is measured through its sweep too. */
    json_t *sweep = json_object_get(req, "sweep");
    struct sweep_spec sw;
    if (json_is_null(sweep))
        sweep = NULL;
    if (sweep && sweep_spec_from_json(sweep, &sw) != 0)
        return worker_failed(id, "sweep: expected a sweep as a job spec normalizes it");

    json_t *params = NULL;
    if (space_resolve(&w->space, json_object_get(req, "params"), settings.size, &params, err,
                      sizeof err) != 0)
        return worker_failed(id, err);

    unsigned timeout_ms = w->timeout_ms;
    uint64_t memory_limit = w->memory_limit;
    json_t *jt = json_object_get(req, "timeout_ms"), *jl = json_object_get(req, "memory_limit");
    json_t *out = json_object_get(req, "output");
    const char *output = json_string_value(json_object_get(out, "path"));
    json_t *bin = json_object_get(out, "binary");
    const char *bad = NULL;
    if (jt && (!json_is_integer(jt) || json_integer_value(jt) < 1 ||
               json_integer_value(jt) > 24 * 3600 * 1000))
        bad = "timeout_ms: expected an integer 1..86400000";
    else if (jl && (!json_is_integer(jl) || json_integer_value(jl) < 0))
        bad = "memory_limit: expected a number of bytes >= 0";
    else if (out && (!json_is_object(out) || !output || !*output ||
                     (bin && !json_is_boolean(bin))))
        bad = "output: expected {\"path\": ..., \"binary\": false}";
    else if (json_object_get(out, "if_below") && !json_is_number(json_object_get(out, "if_below")))
        bad = "output.if_below: expected a number (the score a mesh must be below to be written)";
    if (bad) {
        json_decref(params);
        return worker_failed(id, bad);
    }
    if (jt)
        timeout_ms = (unsigned)json_integer_value(jt);
    if (jl)
        memory_limit = (uint64_t)json_integer_value(jl);

    /* What the evaluation child needs, as one blob the zygote passes on untouched. */
    json_t *blob = json_pack("{s:O, s:o, s:I, s:b}", "params", params, "metric",
                             metric_settings_to_json(&settings), "memory_limit",
                             (json_int_t)memory_limit, "binary", json_is_true(bin));
    if (blob && json_is_number(json_object_get(out, "if_below")) &&
        json_object_set(blob, "write_below", json_object_get(out, "if_below")) < 0) {
        json_decref(blob);
        blob = NULL;
    }
    /* The evaluation child writes its mesh in the geometry's folder, the only place its
     * sandbox lets it write; the worker then moves it to output.path, or with output.inline
     * sends it back in the answer ("mesh_base64"; the caller writes it where it asked,
     * daemon/pool.c does). */
    int inline_mesh = output && json_is_true(json_object_get(out, "inline"));
    json_decref(params);
    if (blob && sweep && json_object_set(blob, "sweep", sweep) < 0) {
        json_decref(blob);
        blob = NULL;
    }
    if (!blob)
        return worker_failed_cause(id, CAUSE_ENVIRONMENT, "worker out of memory");
    /* One area of the model (an area job): the child restricts the model before meshing. */
    json_t *area = json_object_get(req, "area");
    if (area && (!json_is_object(area) || json_object_set(blob, "area", area) != 0)) {
        json_decref(blob);
        return worker_failed(id, "area: expected {\"surface\": tag, \"curves\": [[tag, nodes]]}");
    }

    json_t *answer = NULL;
    struct worker_geometry *g = NULL;
    char mesh_path[PATH_MAX + 64] = "";
    for (int attempt = 0; attempt < 2 && !answer; attempt++) {
        const char *cause = CAUSE_GEOMETRY;
        if (geometry_get(w, path, sha, memory_limit, &g, err, sizeof err, &cause) != 0) {
            answer = worker_failed_cause(NULL, cause, err);
            break;
        }
        if (output) {
            snprintf(mesh_path, sizeof mesh_path, "%s/mesh-%u.msh", g->dir, ++g->outputs);
            json_object_set_new(blob, "output", json_string(mesh_path));
        }
        int lost = 0;
        answer = evaluation_run(g, blob, timeout_ms, memory_limit, &lost);
        if (lost) {
            /* The geometry's process is gone (killed from outside): load it again, once. */
            geometry_drop(w, (size_t)(g - w->cache));
            g = NULL;
            if (attempt == 0) {
                json_decref(answer);
                answer = NULL;
            }
        }
    }
    json_decref(blob);
    const char *st = json_string_value(json_object_get(answer, "status"));
    /* Scored at or above output.if_below: the child wrote nothing, and the answer says so. */
    int written = !json_is_false(json_object_get(answer, "mesh_written"));
    if (answer && output && st && !strcmp(st, "ok") && written) {
        char *bytes = NULL, *b64 = NULL;
        size_t n = 0;
        int e = 0;
        if (worker_read_file(mesh_path, &bytes, &n, err, sizeof err) != 0) {
            json_decref(answer);
            answer = worker_failed_cause(NULL, CAUSE_ENVIRONMENT, err);
        } else if (inline_mesh) {
            if (!(b64 = base64_encode(bytes, n, NULL))) {
                json_decref(answer);
                answer = worker_failed_cause(NULL, CAUSE_ENVIRONMENT, "worker out of memory");
            } else {
                json_object_set_new(answer, "mesh_base64", json_string_nocheck(b64));
                json_object_set_new(answer, "mesh_file", json_string(output));
            }
        } else if ((e = -io_write_file(output, bytes, n, O_TRUNC, 0600)) != 0) {
            /* Any failure to write where the request asked is the machine's (a full disk, a
             * folder that is gone), not the parameters'. */
            char reason[PATH_MAX + 128];
            snprintf(reason, sizeof reason, "cannot write the mesh: %s: %s", output,
                     strerror(e));
            json_decref(answer);
            answer = worker_failed_cause(NULL, CAUSE_ENVIRONMENT, reason);
        } else {
            json_object_set_new(answer, "mesh_file", json_string(output));
        }
        free(b64);
        free(bytes);
    }
    if (mesh_path[0])
        unlink(mesh_path);
    if (answer && id)
        json_object_set(answer, "id", (json_t *)id);
    return answer;
}

json_t *worker_handle_line(struct worker *w, const char *line, size_t len)
{
    json_error_t je;
    json_t *req = json_loadb(line, len, JSON_REJECT_DUPLICATES, &je);
    char reason[400];
    if (!req) {
        snprintf(reason, sizeof reason, "bad request: %s at column %d", je.text, je.column);
        return worker_failed(NULL, reason);
    }
    json_t *id = json_object_get(req, "id");
    const char *op = json_string_value(json_object_get(req, "op"));
    json_t *answer;
    if (!json_is_object(req))
        answer = worker_failed(NULL, "bad request: expected one JSON object");
    else if (!op)
        answer = worker_failed(id, "bad request: missing \"op\" (describe, mesh or inspect)");
    else if (!strcmp(op, "describe")) {
        answer = op_describe(w);
        if (answer && id)
            json_object_set(answer, "id", id);
    } else if (!strcmp(op, "mesh"))
        answer = op_mesh(w, req, id);
    else if (!strcmp(op, "inspect"))
        answer = worker_op_inspect(w, req, id);
    else {
        snprintf(reason, sizeof reason, "bad request: unknown op \"%.64s\" (describe, mesh or "
                 "inspect)",
                 op);
        answer = worker_failed(id, reason);
    }
    json_decref(req);
    return answer;
}
