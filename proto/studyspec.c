/* studyspec.c: job.submit's "study" (studyspec.h). The grid is deterministic: point i always
 * has the same values, which is what lets a restarted daemon find its committed points. */
#include "studyspec.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static const char *const axis_fields[] = {"name", "min", "max", "steps", "values", NULL};

/* One axis: {"name", "min", "max", "steps"} (a real or int parameter), {"name", "values"}
 * (some values of a categorical one) or {"name"} alone (every value of a categorical or
 * bool). Which form fits which parameter type is only known once the adapter's space is at
 * hand: studyspec_attach checks it. *var is the axis as a job variable. */
static int axis_check(const json_t *a, const char *which, json_t **norm, json_t **var,
                      struct rpc_error *e)
{
    const char *name = json_string_value(json_object_get(a, "name"));
    const json_t *mn = json_object_get(a, "min"), *mx = json_object_get(a, "max");
    const json_t *st = json_object_get(a, "steps"), *vals = json_object_get(a, "values");
    const char *k;
    json_t *v;
    char field[32];

    snprintf(field, sizeof field, "params.study.%s", which);
    if (!json_is_object(a))
        return rpc_error_set(e, RPC_INVALID_PARAMS, field,
                             "%s: expected {\"name\", \"min\", \"max\", \"steps\"} or "
                             "{\"name\", \"values\"}", field);
    json_object_foreach((json_t *)a, k, v) {
        size_t i;
        for (i = 0; axis_fields[i] && strcmp(axis_fields[i], k); i++)
            ;
        if (!axis_fields[i])
            return rpc_error_set(e, RPC_INVALID_PARAMS, field, "%s: unknown field '%s'", field,
                                 k);
    }
    if (!name || !*name)
        return rpc_error_set(e, RPC_INVALID_PARAMS, field, "%s.name: expected a parameter name",
                             field);
    if (!mn && !mx && !st) {
        /* A categorical or bool axis: one column per value, in the order given (or the
         * adapter's). jobspec checks the values against the parameter. */
        if (vals && (!json_is_array(vals) || json_array_size(vals) < 2 ||
                     json_array_size(vals) > STUDY_MAX_STEPS))
            return rpc_error_set(e, RPC_INVALID_PARAMS, field,
                                 "%s.values: expected an array of 2..%d values", field,
                                 STUDY_MAX_STEPS);
        *norm = vals ? json_pack("{s:s, s:O}", "name", name, "values", vals)
                     : json_pack("{s:s}", "name", name);
        *var = json_deep_copy(*norm);
        return 0;
    }
    if (vals)
        return rpc_error_set(e, RPC_INVALID_PARAMS, field,
                             "%s: either min, max and steps (a real or int parameter) or "
                             "values (a categorical one)", field);
    if (!json_is_number(mn) || !json_is_number(mx) ||
        !(json_number_value(mn) < json_number_value(mx)))
        return rpc_error_set(e, RPC_INVALID_PARAMS, field,
                             "%s: expected numbers min < max", field);
    if (!json_is_integer(st) || json_integer_value(st) < 2 ||
        json_integer_value(st) > STUDY_MAX_STEPS)
        return rpc_error_set(e, RPC_INVALID_PARAMS, field, "%s.steps: expected an integer 2..%d",
                             field, STUDY_MAX_STEPS);
    *norm = json_pack("{s:s, s:f, s:f, s:I}", "name", name, "min", json_number_value(mn), "max",
                      json_number_value(mx), "steps", json_integer_value(st));
    *var = json_pack("{s:s, s:f, s:f}", "name", name, "min", json_number_value(mn), "max",
                     json_number_value(mx));
    return 0;
}

/* An axis's steps: given for a range, the values' count once attached, 0 before. */
static json_int_t axis_steps(const json_t *axis)
{
    return json_integer_value(json_object_get(axis, "steps"));
}

int studyspec_split(const json_t *params, json_t **job_params, json_t **study,
                    struct rpc_error *e)
{
    const json_t *s = json_object_get(params, "study");
    json_t *x = NULL, *y = NULL, *vx = NULL, *vy = NULL, *copy;
    const char *k;
    json_t *v;

    *study = NULL;
    if (!s) {
        *job_params = json_incref((json_t *)params);
        return 0;
    }
    if (!json_is_object(s))
        return rpc_error_set(e, RPC_INVALID_PARAMS, "params.study",
                             "params.study: expected {\"x\": {...}, \"y\": {...}}");
    json_object_foreach((json_t *)s, k, v)
        if (strcmp(k, "x") && strcmp(k, "y"))
            return rpc_error_set(e, RPC_INVALID_PARAMS, "params.study",
                                 "params.study: unknown field '%s'", k);
    if (json_object_get(params, "variables"))
        return rpc_error_set(e, RPC_INVALID_PARAMS, "params.variables",
                             "params.variables: a study's variables are its two axes; give "
                             "others in \"fixed\"");
    /* A grid is meshed point by point: no generation to seed. */
    const json_t *starts = json_object_get(params, "starts");
    if (starts && !json_is_null(starts))
        return rpc_error_set(e, RPC_INVALID_PARAMS, "params.starts",
                             "params.starts: a study meshes its grid, it has no generation to "
                             "seed");
    if (axis_check(json_object_get(s, "x"), "x", &x, &vx, e) < 0)
        return -1;
    if (axis_check(json_object_get(s, "y"), "y", &y, &vy, e) < 0)
        goto fail;
    if (!strcmp(json_string_value(json_object_get(x, "name")),
                json_string_value(json_object_get(y, "name")))) {
        rpc_error_set(e, RPC_INVALID_PARAMS, "params.study.y",
                      "params.study.y: the same parameter as x");
        goto fail;
    }
    if (axis_steps(x) * axis_steps(y) > STUDYSPEC_MAX_POINTS) {
        rpc_error_set(e, RPC_INVALID_PARAMS, "params.study", "params.study: more than %d grid "
                      "points", STUDYSPEC_MAX_POINTS);
        goto fail;
    }
    copy = json_deep_copy(params);
    json_object_del(copy, "study");
    json_object_set_new(copy, "variables", json_pack("[o, o]", vx, vy));
    json_object_set_new(copy, "starts", json_array());
    *job_params = copy;
    *study = json_pack("{s:o, s:o}", "x", x, "y", y);
    return 0;
fail:
    json_decref(x);
    json_decref(y);
    json_decref(vx);
    json_decref(vy);
    return -1;
}

/* Checks that axis `which` (0 x, 1 y) suits its normalized variable `v`: a range for a real
 * or int parameter, values (or nothing) for a categorical or bool one, whose values it then
 * takes from the variable (jobspec checked them, bool's are 0 and 1) with their count as
 * "steps". */
static int axis_attach(json_t *axis, const json_t *v, const char *which, struct rpc_error *e)
{
    const char *type = json_string_value(json_object_get(v, "type"));
    const char *name = json_string_value(json_object_get(v, "name"));
    char field[32];
    int ranged = json_object_get(axis, "steps") != NULL;
    json_t *vals;

    snprintf(field, sizeof field, "params.study.%s", which);
    if (!type)
        type = "?";
    if (!strcmp(type, "real") || !strcmp(type, "int")) {
        if (!ranged)
            return rpc_error_set(e, RPC_INVALID_PARAMS, field,
                                 "%s: %s is a %s parameter; give min, max and steps", field,
                                 name, type);
        return 0;
    }
    if (strcmp(type, "categorical") && strcmp(type, "bool"))
        return rpc_error_set(e, RPC_INVALID_PARAMS, field,
                             "%s: %s is a %s parameter; a study sweeps real, int, categorical "
                             "or bool parameters", field, name, type);
    if (ranged)
        return rpc_error_set(e, RPC_INVALID_PARAMS, field,
                             "%s: %s is a %s parameter; give its values (or none: all of them), "
                             "not min, max and steps", field, name, type);
    vals = !strcmp(type, "bool") ? json_pack("[i, i]", 0, 1)
                                 : json_deep_copy(json_object_get(v, "values"));
    if (!vals || json_array_size(vals) < 2 || json_array_size(vals) > STUDY_MAX_STEPS) {
        json_decref(vals);
        return rpc_error_set(e, RPC_INVALID_PARAMS, field, "%s: %s needs 2..%d values", field,
                             name, STUDY_MAX_STEPS);
    }
    json_object_set_new(axis, "steps", json_integer((json_int_t)json_array_size(vals)));
    json_object_set_new(axis, "values", vals);
    return 0;
}

int studyspec_attach(json_t *spec, json_t *study, struct rpc_error *e)
{
    const json_t *vars = json_object_get(spec, "variables");
    json_t *x = json_object_get(study, "x"), *y = json_object_get(study, "y");

    if (axis_attach(x, json_array_get(vars, 0), "x", e) < 0 ||
        axis_attach(y, json_array_get(vars, 1), "y", e) < 0) {
        json_decref(study);
        return -1;
    }
    if (axis_steps(x) * axis_steps(y) > STUDYSPEC_MAX_POINTS) {
        json_decref(study);
        return rpc_error_set(e, RPC_INVALID_PARAMS, "params.study", "params.study: more than %d "
                             "grid points", STUDYSPEC_MAX_POINTS);
    }
    json_object_set_new(spec, "study", study);
    return 0;
}

size_t studyspec_points(const json_t *spec, size_t *nx, size_t *ny)
{
    const json_t *s = json_object_get(spec, "study");
    json_int_t a = json_integer_value(json_object_get(json_object_get(s, "x"), "steps"));
    json_int_t b = json_integer_value(json_object_get(json_object_get(s, "y"), "steps"));
    if (!s || a < 2 || b < 2 || a > STUDY_MAX_STEPS || b > STUDY_MAX_STEPS) {
        *nx = *ny = 0;
        return 0;
    }
    *nx = (size_t)a;
    *ny = (size_t)b;
    return *nx * *ny;
}

/* Value k of an axis in GA decoded form (what jobspec_params takes): a range's points evenly
 * spaced, both ends included, an int variable's rounded as the worker gets them (jobspec_params
 * rounds), so the map's labels are what was meshed; a categorical's index k into its values;
 * a bool's k. */
static double axis_value(const json_t *spec, int which, size_t k)
{
    const json_t *a = json_object_get(json_object_get(spec, "study"), which ? "y" : "x");
    const json_t *var = json_array_get(json_object_get(spec, "variables"), (size_t)which);
    double lo = json_number_value(json_object_get(a, "min"));
    double hi = json_number_value(json_object_get(a, "max"));
    double n = (double)json_integer_value(json_object_get(a, "steps"));
    double v = lo + (hi - lo) * (double)k / (n - 1);
    if (json_object_get(a, "values"))
        return (double)k;
    if (!strcmp(json_string_value(json_object_get(var, "type")) ?: "", "int"))
        v = round(v);
    return v;
}

/* Value k of an axis as the parameter's value (the map's label). */
static double axis_label(const json_t *spec, int which, size_t k)
{
    const json_t *a = json_object_get(json_object_get(spec, "study"), which ? "y" : "x");
    const json_t *vals = json_object_get(a, "values");
    if (vals)
        return json_number_value(json_array_get(vals, k));
    return axis_value(spec, which, k);
}

int studyspec_point(const json_t *spec, size_t i, double values[2])
{
    size_t nx, ny;
    if (i >= studyspec_points(spec, &nx, &ny))
        return -1;
    values[0] = axis_value(spec, 0, i % nx);
    values[1] = axis_value(spec, 1, i / nx);
    return 0;
}

int studyspec_matrix(const json_t *spec, const json_t *evals, struct study_map *m)
{
    const json_t *s = json_object_get(spec, "study"), *ev;
    size_t nx, ny, n = studyspec_points(spec, &nx, &ny), i;

    memset(m, 0, sizeof(*m));
    if (!n)
        return -1;
    snprintf(m->x_name, sizeof m->x_name, "%s",
             json_string_value(json_object_get(json_object_get(s, "x"), "name")));
    snprintf(m->y_name, sizeof m->y_name, "%s",
             json_string_value(json_object_get(json_object_get(s, "y"), "name")));
    m->nx = nx;
    m->ny = ny;
    m->x_categorical = json_object_get(json_object_get(s, "x"), "values") != NULL;
    m->y_categorical = json_object_get(json_object_get(s, "y"), "values") != NULL;
    for (i = 0; i < nx; i++)
        m->x[i] = axis_label(spec, 0, i);
    for (i = 0; i < ny; i++)
        m->y[i] = axis_label(spec, 1, i);
    for (i = 0; i < n; i++)
        m->score[i] = NAN;
    json_array_foreach(evals, i, ev) {
        json_int_t g = json_integer_value(json_object_get(ev, "generation"));
        const json_t *sc = json_object_get(ev, "score");
        if (g >= 1 && (size_t)g <= n && json_is_number(sc))
            m->score[g - 1] = json_number_value(sc);
    }
    return 0;
}
