/* metric_json.c: JSON forms of the metric's statistics, settings and scores. */
#include "metric_json.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

/* A number, or null for NAN (JSON has no NaN). */
static json_t *num_or_null(double v)
{
    return isfinite(v) ? json_real(v) : json_null();
}

/* The fields of struct metric_stats, in one table so writing and reading cannot drift. */
enum field_kind { F_COUNT, F_REAL };
static const struct {
    const char *name;
    enum field_kind kind;
    size_t offset;
} stats_fields[] = {
#define C(f) {#f, F_COUNT, offsetof(struct metric_stats, f)}
#define R(f) {#f, F_REAL, offsetof(struct metric_stats, f)}
    C(nodes), C(elements), C(quads), C(triangles), C(inverted), C(interior4), C(boundary2),
    R(area), R(aspect_ratio_mean), R(aspect_ratio_dev), R(corner_angle_excess_mean),
    R(corner_angle_excess_dev), R(parallel_deviation_mean), R(parallel_deviation_dev),
    C(shape_elements), C(shape_quads), R(max_edge), C(oversize), R(longest_edge),
#undef C
#undef R
};

json_t *metric_stats_to_json(const struct metric_stats *st)
{
    json_t *o = json_object();
    size_t i;

    if (!o)
        return NULL;
    for (i = 0; i < sizeof(stats_fields) / sizeof(stats_fields[0]); i++) {
        const char *p = (const char *)st + stats_fields[i].offset;
        json_t *v = stats_fields[i].kind == F_COUNT
                        ? json_integer((json_int_t) * (const size_t *)p)
                        : num_or_null(*(const double *)p);
        if (json_object_set_new(o, stats_fields[i].name, v) < 0) {
            json_decref(o);
            return NULL;
        }
    }
    return o;
}

int metric_stats_from_json(const json_t *j, struct metric_stats *st, char *err, size_t errlen)
{
    size_t i;

    memset(st, 0, sizeof(*st));
    if (!json_is_object(j)) {
        snprintf(err, errlen, "stats: expected an object");
        return MESH_EINVAL;
    }
    for (i = 0; i < sizeof(stats_fields) / sizeof(stats_fields[0]); i++) {
        json_t *v = json_object_get(j, stats_fields[i].name);
        char *p = (char *)st + stats_fields[i].offset;
        if (stats_fields[i].kind == F_COUNT) {
            if (!json_is_integer(v) || json_integer_value(v) < 0) {
                snprintf(err, errlen, "stats.%s: expected a non-negative integer",
                         stats_fields[i].name);
                return MESH_EINVAL;
            }
            *(size_t *)p = (size_t)json_integer_value(v);
        } else if (json_is_null(v)) {
            *(double *)p = NAN;
        } else if (json_is_number(v)) {
            *(double *)p = json_number_value(v);
        } else {
            snprintf(err, errlen, "stats.%s: expected a number or null", stats_fields[i].name);
            return MESH_EINVAL;
        }
    }
    return 0;
}

struct named_double {
    const char *name;
    size_t offset;
    double perfect; /* typical values may not equal it: eq. (2) would divide by zero */
};

static const struct named_double weight_fields[] = {
    {"pattern", offsetof(struct metric_weights, pattern), 0},
    {"quality", offsetof(struct metric_weights, quality), 0},
    {"count", offsetof(struct metric_weights, count), 0},
    {"triangle", offsetof(struct metric_weights, triangle), 0},
    {"oversize", offsetof(struct metric_weights, oversize), 0},
    {"invalid", offsetof(struct metric_weights, invalid), 0},
    {NULL, 0, 0},
};

static const struct named_double typical_fields[] = {
    {"aspect_ratio_mean", offsetof(struct metric_typical, aspect_ratio_mean), 1},
    {"aspect_ratio_dev", offsetof(struct metric_typical, aspect_ratio_dev), 0},
    {"corner_angle_mean", offsetof(struct metric_typical, corner_angle_mean), 0},
    {"corner_angle_dev", offsetof(struct metric_typical, corner_angle_dev), 0},
    {"parallel_deviation_mean", offsetof(struct metric_typical, parallel_deviation_mean), 0},
    {"parallel_deviation_dev", offsetof(struct metric_typical, parallel_deviation_dev), 0},
    {NULL, 0, 0},
};

static int read_group(const json_t *j, const char *group, const struct named_double *fields,
                      void *base, int is_typical, char *err, size_t errlen)
{
    const char *key;
    json_t *v;

    if (!json_is_object(j)) {
        snprintf(err, errlen, "%s: expected an object", group);
        return MESH_EINVAL;
    }
    json_object_foreach((json_t *)j, key, v) {
        const struct named_double *f;
        double x;
        for (f = fields; f->name && strcmp(f->name, key) != 0; f++)
            ;
        if (!f->name) {
            snprintf(err, errlen, "%s.%s: unknown field", group, key);
            return MESH_EINVAL;
        }
        if (!json_is_number(v) || !isfinite(x = json_number_value(v))) {
            snprintf(err, errlen, "%s.%s: expected a number", group, key);
            return MESH_EINVAL;
        }
        if (is_typical ? !(x > f->perfect) : x < 0) {
            snprintf(err, errlen,
                     is_typical ? "%s.%s: must be greater than its perfect value %g"
                                : "%s.%s: must not be negative",
                     group, key, f->perfect);
            return MESH_EINVAL;
        }
        *(double *)((char *)base + f->offset) = x;
    }
    return 0;
}

int metric_settings_from_json(const json_t *j, struct metric_settings *s, char *err,
                              size_t errlen)
{
    const char *key;
    json_t *v;
    int rc;

    if (!json_is_object(j)) {
        snprintf(err, errlen, "metric: expected an object");
        return MESH_EINVAL;
    }
    json_object_foreach((json_t *)j, key, v) {
        if (!strcmp(key, "size") || !strcmp(key, "max_edge")) {
            double x;
            if (json_is_null(v)) {
                x = 0;
            } else if (!json_is_number(v) || !isfinite(x = json_number_value(v)) || x <= 0) {
                snprintf(err, errlen, "metric.%s: expected a positive number or null", key);
                return MESH_EINVAL;
            }
            if (!strcmp(key, "size"))
                s->size = x;
            else
                s->max_edge = x;
        } else if (!strcmp(key, "weights")) {
            if ((rc = read_group(v, "metric.weights", weight_fields, &s->weights, 0, err,
                                 errlen)) < 0)
                return rc;
        } else if (!strcmp(key, "typical")) {
            if ((rc = read_group(v, "metric.typical", typical_fields, &s->typical, 1, err,
                                 errlen)) < 0)
                return rc;
        } else {
            snprintf(err, errlen, "metric.%s: unknown field (expected size, max_edge, weights, "
                                  "typical)", key);
            return MESH_EINVAL;
        }
    }
    return 0;
}

static json_t *group_to_json(const struct named_double *fields, const void *base)
{
    json_t *o = json_object();
    const struct named_double *f;

    for (f = fields; o && f->name; f++)
        json_object_set_new(o, f->name, json_real(*(const double *)((const char *)base +
                                                                     f->offset)));
    return o;
}

json_t *metric_settings_to_json(const struct metric_settings *s)
{
    return json_pack("{s:o, s:o, s:o, s:o}", "size",
                     s->size > 0 ? json_real(s->size) : json_null(), "max_edge",
                     s->max_edge > 0 ? json_real(s->max_edge) : json_null(), "weights",
                     group_to_json(weight_fields, &s->weights), "typical",
                     group_to_json(typical_fields, &s->typical));
}

json_t *metric_report_to_json(const struct metric_stats *st, const struct metric_score *sc)
{
    return json_pack(
        "{s:I, s:I, s:I, s:I, s:I, s:o, s:{s:o, s:o}, s:{s:o, s:o}, s:{s:o, s:o}, s:o, s:o, "
        "s:o, s:o, s:o, s:o, s:o, s:{s:I, s:I, s:I}, s:o}",
        "nodes", (json_int_t)st->nodes, "elements", (json_int_t)st->elements, "quads",
        (json_int_t)st->quads, "triangles", (json_int_t)st->triangles, "inverted",
        (json_int_t)st->inverted, "area", num_or_null(st->area), "aspect_ratio", "mean",
        num_or_null(st->aspect_ratio_mean), "dev", num_or_null(st->aspect_ratio_dev),
        "corner_angle_excess", "mean", num_or_null(st->corner_angle_excess_mean), "dev",
        num_or_null(st->corner_angle_excess_dev), "parallel_deviation", "mean",
        num_or_null(st->parallel_deviation_mean), "dev", num_or_null(st->parallel_deviation_dev),
        "element_quality", num_or_null(sc->element_quality), "pattern", num_or_null(sc->pattern),
        "element_count", num_or_null(sc->element_count), "triangle", num_or_null(sc->triangle),
        "oversize", num_or_null(sc->oversize), "invalid", num_or_null(sc->invalid), "total",
        num_or_null(sc->total), "pattern_counts", "interior4", (json_int_t)st->interior4,
        "boundary2", (json_int_t)st->boundary2, "nodes", (json_int_t)st->nodes, "longest_edge",
        num_or_null(st->longest_edge));
}
