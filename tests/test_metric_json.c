/* test_metric_json.c: mesh/metric_json.c: the JSON forms round-trip and bad settings are refused
 * with a message naming the field. */
#include <criterion/criterion.h>
#include <math.h>
#include <string.h>

#include "../mesh/metric_json.h"

Test(metric_json, stats_round_trip_keeps_nulls)
{
    struct metric_stats a, b;
    char err[256];
    json_t *j;
    memset(&a, 0, sizeof(a));
    a.nodes = 10;
    a.elements = 7;
    a.quads = 6;
    a.triangles = 1;
    a.interior4 = 2;
    a.boundary2 = 5;
    a.area = 2.5;
    a.aspect_ratio_mean = 1.25;
    a.parallel_deviation_mean = NAN;
    a.parallel_deviation_dev = NAN;
    a.oversize = 3;
    a.max_edge = 0.3;
    j = metric_stats_to_json(&a);
    cr_assert_not_null(j);
    cr_expect(json_is_null(json_object_get(j, "parallel_deviation_mean")));
    cr_assert_eq(metric_stats_from_json(j, &b, err, sizeof(err)), 0, "%s", err);
    cr_expect_eq(b.nodes, 10);
    cr_expect_eq(b.boundary2, 5);
    cr_expect_eq(b.oversize, 3);
    cr_expect_float_eq(b.area, 2.5, 0);
    cr_expect_float_eq(b.max_edge, 0.3, 0);
    cr_expect(isnan(b.parallel_deviation_mean));
    json_decref(j);
}

Test(metric_json, stats_missing_field_is_named)
{
    struct metric_stats st;
    char err[256];
    json_t *j = json_pack("{s:i}", "nodes", 3);
    cr_expect_lt(metric_stats_from_json(j, &st, err, sizeof(err)), 0);
    cr_expect(strstr(err, "stats.elements") != NULL, "%s", err);
    json_decref(j);
}

static const struct {
    const char *json, *fragment;
} bad_settings[] = {
    {"{\"size\": -1}", "metric.size"},
    {"{\"size\": \"big\"}", "metric.size"},
    {"{\"colour\": 1}", "metric.colour: unknown field"},
    {"{\"weights\": {\"pattern\": -3}}", "metric.weights.pattern: must not be negative"},
    {"{\"weights\": {\"beauty\": 1}}", "metric.weights.beauty: unknown field"},
    {"{\"weights\": [1, 2]}", "metric.weights: expected an object"},
    {"{\"typical\": {\"aspect_ratio_mean\": 1}}", "metric.typical.aspect_ratio_mean"},
    {"{\"typical\": {\"corner_angle_dev\": 0}}", "metric.typical.corner_angle_dev"},
    {"[1]", "metric: expected an object"},
};

Test(metric_json, bad_settings_name_the_field)
{
    size_t i;
    for (i = 0; i < sizeof(bad_settings) / sizeof(bad_settings[0]); i++) {
        struct metric_settings s;
        char err[256] = "";
        json_t *j = json_loads(bad_settings[i].json, JSON_DECODE_ANY, NULL);
        cr_assert_not_null(j);
        metric_settings_default(&s);
        cr_expect_lt(metric_settings_from_json(j, &s, err, sizeof(err)), 0, "%s accepted",
                     bad_settings[i].json);
        cr_expect(strstr(err, bad_settings[i].fragment) != NULL, "%s: got '%s'",
                  bad_settings[i].json, err);
        json_decref(j);
    }
}

Test(metric_json, settings_update_only_given_fields)
{
    struct metric_settings s, back;
    char err[256];
    json_t *j = json_loads("{\"size\": 0.5, \"weights\": {\"pattern\": 5}, "
                           "\"typical\": {\"aspect_ratio_mean\": 2}}", 0, NULL), *out;
    metric_settings_default(&s);
    cr_assert_eq(metric_settings_from_json(j, &s, err, sizeof(err)), 0, "%s", err);
    cr_expect_float_eq(s.size, 0.5, 0);
    cr_expect_float_eq(s.weights.pattern, 5, 0);
    cr_expect_float_eq(s.weights.quality, 2, 0);
    cr_expect_float_eq(s.typical.aspect_ratio_mean, 2, 0);
    cr_expect_float_eq(s.typical.aspect_ratio_dev, 0.25, 0);
    out = metric_settings_to_json(&s);
    metric_settings_default(&back);
    cr_assert_eq(metric_settings_from_json(out, &back, err, sizeof(err)), 0, "%s", err);
    cr_expect(memcmp(&s, &back, sizeof(s)) == 0, "settings survive a JSON round trip");
    json_decref(out);
    json_decref(j);
}

Test(metric_json, report_has_the_documented_keys)
{
    static const char *keys[] = {"nodes", "elements", "quads", "triangles", "inverted", "area",
                                 "aspect_ratio", "corner_angle_excess", "parallel_deviation",
                                 "element_quality", "pattern", "element_count", "triangle",
                                 "oversize", "invalid", "total"};
    struct metric_stats st;
    struct metric_score sc;
    struct metric_settings s;
    json_t *r;
    size_t i;
    memset(&st, 0, sizeof(st));
    st.nodes = 4;
    st.elements = 1;
    st.quads = 1;
    st.area = 1;
    st.aspect_ratio_mean = 1;
    metric_settings_default(&s);
    metric_score(&st, &s, &sc);
    r = metric_report_to_json(&st, &sc);
    cr_assert_not_null(r);
    for (i = 0; i < sizeof(keys) / sizeof(keys[0]); i++)
        cr_expect_not_null(json_object_get(r, keys[i]), "missing %s", keys[i]);
    cr_expect(json_is_null(json_object_get(r, "element_count")), "no size: null");
    cr_expect(json_is_number(json_object_get(json_object_get(r, "aspect_ratio"), "mean")));
    json_decref(r);
}
