/* jobspec_starts.c: a job's start designs — params.starts, or the adapter's own for the guided
 * preset, into the spec's "starts", and one of them back into GA values (proto/jobspec.h).
 * Starts are advice: the adapter's never make a job fail; a request's are checked as "fixed"
 * is, since a mistyped one would otherwise be silently meaningless.
 */
#include "jobspec.h"

#include <stdio.h>
#include <string.h>

#include "jobspec_int.h"

/* The normalized value of `v` for `p`: {"relative": r} as given, any other as its number (a
 * bool as 0/1), or NULL with *why set. size: metric.size, 0 = none. */
static json_t *start_value(const struct adapter_param *p, const json_t *v, double size,
                           char *why, size_t whylen)
{
    double x;
    if (space_value(p, v, size, &x, why, whylen) != 0)
        return NULL;
    if (json_is_object(v))
        return json_pack("{s:f}", "relative", json_number_value(json_object_get(v, "relative")));
    return space_number_json(x);
}

/* One start of the request, checked strictly (new reference), or NULL with *e naming the
 * field: params.starts[i].NAME. */
static json_t *start_given(const struct jobspec_space *s, const json_t *start, size_t i,
                           double size, struct rpc_error *e)
{
    char field[RPC_FIELD_MAX], why[256];
    const char *key;
    json_t *out, *v, *x;

    rpc_field_path(field, sizeof field, "params.starts[%zu]", i);
    if (!json_is_object(start)) {
        rpc_error_set(e, RPC_INVALID_PARAMS, field, "%s: expected an object {parameter: value}",
                      field);
        return NULL;
    }
    if (!(out = json_object()))
        goto oom;
    json_object_foreach((json_t *)start, key, v) {
        const struct adapter_param *p = space_find(&s->space, key);
        rpc_field_path(field, sizeof field, "params.starts[%zu].%.100s", i, key);
        if (!p) {
            rpc_error_set(e, RPC_INVALID_PARAMS, field, "%s: unknown parameter for adapter %s",
                          field, s->adapter);
            goto fail;
        }
        if (!(x = start_value(p, v, size, why, sizeof why))) {
            rpc_error_set(e, RPC_INVALID_PARAMS, field, "%s: %s", field, why);
            goto fail;
        }
        if (json_object_set_new(out, p->name, x) < 0)
            goto oom;
    }
    return out;
oom:
    rpc_error_set(e, RPC_INTERNAL_ERROR, NULL, "out of memory");
fail:
    json_decref(out);
    return NULL;
}

/* One start of the adapter's description (new reference; NULL: left out, or out of memory
 * with *oom set). The worker already left out what its space refuses; what depends on the
 * job is settled here: a relative length without a target size, or outside the parameter's
 * range at this one, is dropped from the start, which keeps its other settings (without S
 * the recommended variables tune no size either). A start naming a parameter the
 * description lacks, or any other value it refuses, is left out whole. */
static json_t *start_of_adapter(const struct jobspec_space *s, const json_t *start, double size,
                                int *oom)
{
    char why[256];
    const char *key;
    json_t *out, *v, *x;

    if (!json_is_object(start))
        return NULL;
    if (!(out = json_object()))
        goto oom;
    json_object_foreach((json_t *)start, key, v) {
        const struct adapter_param *p = space_find(&s->space, key);
        if (!p)
            goto drop;
        if (!(x = start_value(p, v, size, why, sizeof why))) {
            if (json_is_object(v) && p->relative)
                continue;
            goto drop;
        }
        if (json_object_set_new(out, p->name, x) < 0)
            goto oom;
    }
    return out;
oom:
    *oom = 1;
drop:
    json_decref(out);
    return NULL;
}

json_t *jobspec_starts_normalize(const struct jobspec_space *s, const json_t *given,
                                 const json_t *desc, const char *preset, double size,
                                 struct rpc_error *e)
{
    json_t *out = json_array(), *v, *norm;
    size_t i;
    int oom = 0;

    if (!out)
        goto oom;
    if (!given || json_is_null(given)) {
        /* The paper's presets stay the paper's algorithm: no designs of ours in them. */
        if (!preset || strcmp(preset, "guided") != 0)
            return out;
        json_array_foreach(json_object_get(desc, "starts"), i, v) {
            if (json_array_size(out) == JOBSPEC_MAX_STARTS)
                break;
            if ((norm = start_of_adapter(s, v, size, &oom)) && json_array_append_new(out, norm))
                goto oom;
            if (oom)
                goto oom;
        }
        return out;
    }
    if (!json_is_array(given) || json_array_size(given) > JOBSPEC_MAX_STARTS) {
        rpc_error_set(e, RPC_INVALID_PARAMS, "params.starts", "params.starts: expected an array "
                      "of at most %d parameter objects", JOBSPEC_MAX_STARTS);
        goto fail;
    }
    json_array_foreach(given, i, v) {
        if (!(norm = start_given(s, v, i, size, e)))
            goto fail;
        if (json_array_append_new(out, norm) < 0)
            goto oom;
    }
    return out;
oom:
    rpc_error_set(e, RPC_INTERNAL_ERROR, NULL, "out of memory");
fail:
    json_decref(out);
    return NULL;
}

int jobspec_start_values(const json_t *spec, const json_t *start, double *values)
{
    double size = json_number_value(json_object_get(json_object_get(spec, "metric"), "size"));
    json_t *abs = json_object(), *v;
    const char *key;
    int rc = -1;

    if (!abs || !json_is_object(start))
        goto out;
    /* jobspec_values_from_params takes lengths as the store keeps them, absolute: a relative
     * one is resolved against this job's S and turned back into its fraction there. */
    json_object_foreach((json_t *)start, key, v) {
        const json_t *r = json_object_get(v, "relative");
        json_t *x = json_is_number(r) ? json_real(json_number_value(r) * size)
                                      : json_incref(v);
        if (json_object_set_new(abs, key, x) < 0)
            goto out;
    }
    rc = jobspec_values_from_params(spec, abs, size, 1, values);
out:
    json_decref(abs);
    return rc;
}
