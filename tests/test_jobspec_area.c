/* test_jobspec_area.c: proto/jobspec_area.c — the "areas" field and phase 1's plan on hand-made
 * topologies: node counts from curve lengths and S, the even-boundary rule (an own curve, a
 * shared curve between two odd areas, a path through an even neighbour, none left), the user's
 * counts, names and physical groups, and the area's part of the clone key. */
#include <criterion/criterion.h>
#include <string.h>

#include "../proto/jobspec_area.h"

/* Two areas side by side: surface 1 bounded by curves 1, 2, 3, 4 and surface 2 by 3, 5, 6, 7
 * (curve 3 between them). */
static json_t *topology(double l1, double l2, double l5)
{
    return json_pack("{s:{s:[[i,f],[i,f],[i,f],[i,f],[i,f],[i,f],[i,f]], s:[[i,[i,i,i,i]], "
                     "[i,[i,i,i,i]]], s:{s:[i,i], s:[i]}}}",
                     "topology", "curves", 1, l1, 2, l2, 3, 2.0, 4, 1.0, 5, l5, 6, 2.0, 7, 1.0,
                     "surfaces", 1, 1, 2, -3, -4, 2, 3, 5, 6, 7, "groups", "skin", 1, 2,
                     "left", 1);
}

/* A planned spec for `areas` (job.submit's form) over `inspection` (stolen) at target size
 * `size`, or NULL with e. */
static json_t *plan_at(const char *areas_json, json_t *inspection, double size,
                       struct rpc_error *e)
{
    json_t *params = json_pack("{s:o}", "areas", json_loads(areas_json, JSON_DECODE_ANY, NULL));
    json_t *rest = NULL, *areas = NULL;
    json_t *spec = json_pack("{s:{s:f}, s:[]}", "metric", "size", size, "variables");
    cr_assert_eq(jobspec_area_split(params, &rest, &areas, e), 0, "%s", e->message);
    cr_assert_null(json_object_get(rest, "areas"));
    cr_assert_eq(jobspec_area_attach(spec, areas, e), 0, "%s", e->message);
    int rc = jobspec_area_plan(spec, inspection, e);
    json_decref(params);
    json_decref(rest);
    json_decref(inspection);
    if (rc != 0) {
        json_decref(spec);
        return NULL;
    }
    return spec;
}

static json_t *plan(const char *areas_json, json_t *inspection, struct rpc_error *e)
{
    return plan_at(areas_json, inspection, 1.0, e);
}

static long nodes_of(const json_t *spec, int curve)
{
    char key[16];
    snprintf(key, sizeof key, "%d", curve);
    return (long)json_integer_value(
        json_object_get(json_object_get(json_object_get(spec, "areas"), "curves"), key));
}

static long edges_of(const json_t *spec, size_t area)
{
    const json_t *a = json_array_get(json_object_get(json_object_get(spec, "areas"), "list"),
                                     area), *c;
    size_t i;
    long n = 0;
    json_array_foreach(json_object_get(a, "curves"), i, c)
        n += json_integer_value(json_array_get(c, 1)) - 1;
    return n;
}

Test(jobspec_area, counts_from_length_and_size)
{
    struct rpc_error e;
    json_t *s = plan("\"each\"", topology(2.0, 1.0, 1.0), &e);
    cr_assert_not_null(s, "%s", e.message);
    cr_assert_eq(jobspec_area_count(s), 2);
    cr_assert_eq(nodes_of(s, 1), 3);
    cr_assert_eq(nodes_of(s, 2), 2);
    cr_assert_eq(nodes_of(s, 3), 3);
    cr_assert_eq(edges_of(s, 0), 6);
    cr_assert_eq(edges_of(s, 1), 6);
    /* the boundary as the worker fixes it: curve tags without their orientation's sign */
    const json_t *a0 = json_array_get(json_object_get(json_object_get(s, "areas"), "list"), 0);
    cr_assert_eq(json_integer_value(json_array_get(json_array_get(json_object_get(a0, "curves"),
                                                                  2), 0)), 3);
    json_decref(s);
}

Test(jobspec_area, an_odd_area_takes_an_edge_on_a_curve_of_its_own)
{
    struct rpc_error e;
    /* curve 1 of length 3: 3 edges, area 1 has 7 (each curve by its own length) */
    json_t *s = plan("{\"select\": \"each\", \"divisions\": \"areas\"}", topology(3.0, 1.0, 1.0),
                     &e);
    cr_assert_not_null(s, "%s", e.message);
    cr_assert_eq(edges_of(s, 0) % 2, 0);
    cr_assert_eq(edges_of(s, 1), 6);  /* the neighbour untouched */
    cr_assert_eq(nodes_of(s, 3), 3);  /* so is the shared curve */
    json_decref(s);
}

Test(jobspec_area, two_odd_neighbours_share_the_extra_edge)
{
    struct rpc_error e;
    /* both areas odd, their own curves fixed by the user: curve 3 takes the edge */
    json_t *s = plan("{\"select\": \"each\", \"curves\": {\"1\": 4, \"2\": 2, \"4\": 2, \"5\": 2,"
                     " \"6\": 4, \"7\": 2}}", topology(2.0, 1.0, 1.0), &e);
    cr_assert_not_null(s, "%s", e.message);
    cr_assert_eq(nodes_of(s, 3), 4);
    cr_assert_eq(nodes_of(s, 1), 4);
    cr_assert_eq(edges_of(s, 0), 3 + 1 + 3 + 1);
    cr_assert_eq(edges_of(s, 1), 3 + 1 + 3 + 1);
    json_decref(s);
}

Test(jobspec_area, an_odd_area_reaches_a_free_curve_through_its_neighbour)
{
    struct rpc_error e;
    /* area 1 odd with its own curves fixed; area 2 even: curve 3 and one of area 2's own
     * curves each take an edge */
    json_t *s = plan("{\"select\": \"each\", \"curves\": {\"1\": 4, \"2\": 2, \"4\": 2}}",
                     topology(2.0, 1.0, 1.0), &e);
    cr_assert_not_null(s, "%s", e.message);
    cr_assert_eq(nodes_of(s, 3), 4);
    cr_assert_eq(edges_of(s, 0) % 2, 0);
    cr_assert_eq(edges_of(s, 1) % 2, 0);
    cr_assert_eq(edges_of(s, 1), 8);
    json_decref(s);
}

Test(jobspec_area, nothing_left_to_change_is_refused_unless_odd_is_allowed)
{
    struct rpc_error e;
    const char *all = "\"curves\": {\"1\": 4, \"2\": 2, \"3\": 3, \"4\": 2, \"5\": 2, "
                      "\"6\": 3, \"7\": 2}";
    char req[256];
    snprintf(req, sizeof req, "{\"select\": \"each\", %s}", all);
    cr_assert_null(plan(req, topology(2.0, 1.0, 1.0), &e));
    cr_assert_eq(e.code, -32602);
    cr_assert(strstr(e.message, "surface 1") && strstr(e.message, "odd"), "%s", e.message);
    snprintf(req, sizeof req, "{\"select\": \"each\", \"even\": false, %s}", all);
    json_t *s = plan(req, topology(2.0, 1.0, 1.0), &e);
    cr_assert_not_null(s, "%s", e.message);
    cr_assert_eq(edges_of(s, 0), 7);
    json_decref(s);
}

Test(jobspec_area, names_groups_and_tags)
{
    struct rpc_error e;
    json_t *s = plan("[\"skin\"]", topology(2.0, 1.0, 1.0), &e);
    cr_assert_not_null(s, "%s", e.message);
    const json_t *list = json_object_get(json_object_get(s, "areas"), "list");
    cr_assert_eq(json_array_size(list), 2);
    /* a group of the surface alone names it; else the first group that holds it */
    cr_assert_str_eq(json_string_value(json_object_get(json_array_get(list, 0), "name")), "left");
    cr_assert_str_eq(json_string_value(json_object_get(json_array_get(list, 1), "name")), "skin");
    json_decref(s);
    s = plan("[2, \"left\", 2]", topology(2.0, 1.0, 1.0), &e);
    cr_assert_not_null(s, "%s", e.message);
    list = json_object_get(json_object_get(s, "areas"), "list");
    cr_assert_eq(json_array_size(list), 2); /* each surface once, in the order named */
    cr_assert_eq(json_integer_value(json_object_get(json_array_get(list, 0), "surface")), 2);
    json_decref(s);
    cr_assert_null(plan("[\"nope\"]", topology(2.0, 1.0, 1.0), &e));
    cr_assert(strstr(e.message, "nope"), "%s", e.message);
    cr_assert_null(plan("[9]", topology(2.0, 1.0, 1.0), &e));
    cr_assert(strstr(e.message, "no surface 9"), "%s", e.message);
    cr_assert_null(plan("\"each\"", json_object(), &e));
    cr_assert(strstr(e.message, "topology"), "%s", e.message);
}

Test(jobspec_area, malformed_areas_are_refused)
{
    static const char *const bad[] = {"\"some\"", "[]", "[0]", "[1.5]", "{\"select\": \"each\", "
                                      "\"colour\": 1}", "{\"select\": \"each\", \"curves\": "
                                      "{\"3\": 1}}", "{\"select\": \"each\", \"curves\": "
                                      "{\"x\": 3}}", "{\"select\": \"each\", \"even\": 1}", "7"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        struct rpc_error e;
        json_t *params = json_pack("{s:o}", "areas", json_loads(bad[i], JSON_DECODE_ANY, NULL));
        json_t *rest = NULL, *areas = NULL;
        cr_assert_eq(jobspec_area_split(params, &rest, &areas, &e), -1, "%s", bad[i]);
        cr_assert_eq(e.code, -32602);
        cr_assert(strncmp(e.field, "params.areas", 12) == 0, "%s: %s", bad[i], e.field);
        json_decref(params);
    }
    /* what an area job needs of the rest of the spec */
    struct rpc_error e;
    json_t *spec = json_pack("{s:{}, s:[]}", "metric", "variables");
    cr_assert_eq(jobspec_area_attach(spec, json_pack("{s:s}", "select", "each"), &e), -1);
    cr_assert_str_eq(e.field, "params.metric.size");
    json_decref(spec);
    spec = json_pack("{s:{s:f}, s:[{s:s}]}", "metric", "size", 1.0, "variables", "name",
                     "Mesh.SubdivisionAlgorithm");
    cr_assert_eq(jobspec_area_attach(spec, json_pack("{s:s}", "select", "each"), &e), -1);
    cr_assert(strstr(e.message, "SubdivisionAlgorithm"), "%s", e.message);
    json_decref(spec);
}

Test(jobspec_area, an_area_job_spec_and_its_key)
{
    struct rpc_error e;
    json_t *s = plan("\"each\"", topology(2.0, 1.0, 1.0), &e);
    /* the areas seed the job's resolved start designs */
    json_object_set_new(s, "starts", json_pack("[{s:i}]", "Mesh.Smoothing", 3));
    json_t *c0 = jobspec_area_child(s, 0), *c1 = jobspec_area_child(s, 1);
    cr_assert_not_null(c0);
    cr_assert_null(json_object_get(c0, "areas"));
    cr_expect(json_equal(json_object_get(c1, "starts"), json_object_get(s, "starts")));
    cr_assert_eq(json_integer_value(json_object_get(json_object_get(c1, "area"), "surface")), 2);
    cr_assert_null(jobspec_area_child(s, 2));
    long long k0 = jobspec_area_key(c0), k1 = jobspec_area_key(c1);
    cr_assert_geq(k0, 0);
    cr_assert_lt(k0, 1LL << 53);
    cr_assert_neq(k0, k1);
    /* the name does not decide the mesh; the counts do */
    json_t *renamed = json_deep_copy(c0);
    json_object_set_new(json_object_get(renamed, "area"), "name", json_string("other"));
    cr_assert_eq(jobspec_area_key(renamed), k0);
    json_array_set_new(json_array_get(json_object_get(json_object_get(renamed, "area"), "curves"),
                                      0), 1, json_integer(9));
    cr_assert_neq(jobspec_area_key(renamed), k0);
    cr_assert_eq(jobspec_area_key(s), -1);
    json_decref(renamed);
    json_decref(c0);
    json_decref(c1);
    json_decref(s);
}

/* The free curves of area i (its "free" list) as a bit mask of curve tags 1..30. */
static unsigned free_mask(const json_t *spec, size_t i)
{
    const json_t *a = json_array_get(json_object_get(json_object_get(spec, "areas"), "list"), i);
    const json_t *t;
    size_t k;
    unsigned m = 0;
    json_array_foreach(json_object_get(a, "free"), k, t)
        m |= 1u << json_integer_value(t);
    return m;
}

static const json_t *area_of(const json_t *spec, size_t i)
{
    return json_array_get(json_object_get(json_object_get(spec, "areas"), "list"), i);
}

Test(jobspec_area, the_first_wave_chooses_shared_curves_the_next_waits)
{
    struct rpc_error e;
    json_t *s = plan("{\"select\": \"each\", \"curves\": {\"1\": 3}}", topology(2.0, 1.0, 1.0),
                     &e);
    cr_assert_not_null(s, "%s", e.message);
    cr_assert_str_eq(json_string_value(json_object_get(json_object_get(s, "areas"),
                                                       "divisions")), "matched", "the default");
    json_decref(s);
    s = plan("{\"select\": \"each\", \"curves\": {\"1\": 3}, \"divisions\": \"areas\"}",
             topology(2.0, 1.0, 1.0), &e);
    cr_assert_not_null(s, "%s", e.message);
    /* neighbours: two waves; the shared curve 3 is the first's; curve 1 is the user's */
    cr_assert_eq(json_integer_value(json_object_get(area_of(s, 0), "wave")), 0);
    cr_assert_eq(json_integer_value(json_object_get(area_of(s, 1), "wave")), 1);
    cr_assert_eq(free_mask(s, 0), (1u << 2) | (1u << 3) | (1u << 4));
    cr_assert_eq(free_mask(s, 1), (1u << 5) | (1u << 6) | (1u << 7));
    cr_assert_null(json_object_get(area_of(s, 0), "pending"));
    cr_assert(json_is_true(json_object_get(area_of(s, 1), "pending")));
    cr_assert_eq(json_real_value(json_object_get(area_of(s, 1), "size")), 1.0);
    /* what the worker gets: the rule's inputs; the key changes with them */
    json_t *c0 = jobspec_area_child(s, 0), *r = jobspec_area_request(c0);
    cr_assert(json_equal(json_object_get(r, "free"), json_object_get(area_of(s, 0), "free")));
    cr_assert(json_is_true(json_object_get(r, "even")));
    cr_assert_null(json_object_get(r, "wave"));
    long long k = jobspec_area_key(c0);
    json_object_set_new(json_object_get(c0, "area"), "free", json_array());
    cr_assert_neq(jobspec_area_key(c0), k);
    json_t *c1 = jobspec_area_child(s, 1);
    cr_assert(jobspec_area_pending(c1));
    cr_assert_not(jobspec_area_pending(s));
    json_decref(c1);
    json_decref(r);
    json_decref(c0);
    json_decref(s);
    /* "plan": nothing chosen, nothing waits */
    s = plan("{\"select\": [2, 1], \"divisions\": \"plan\"}", topology(2.0, 1.0, 1.0), &e);
    cr_assert_not_null(s, "%s", e.message);
    cr_assert_eq(free_mask(s, 0) | free_mask(s, 1), 0);
    cr_assert_null(json_object_get(area_of(s, 1), "pending"));
    json_decref(s);
    /* the list's order is the waves' order: surface 2 first chooses curve 3 */
    s = plan("{\"select\": [2, 1], \"divisions\": \"areas\"}", topology(2.0, 1.0, 1.0), &e);
    cr_assert_not_null(s, "%s", e.message);
    cr_assert(free_mask(s, 0) & (1u << 3));
    cr_assert_eq(free_mask(s, 1) & (1u << 3), 0);
    json_decref(s);
    json_t *bad = json_pack("{s:{s:s, s:s}}", "areas", "select", "each", "divisions", "some");
    json_t *rest = NULL, *areas = NULL;
    cr_assert_eq(jobspec_area_split(bad, &rest, &areas, &e), -1);
    cr_assert_str_eq(e.field, "params.areas.divisions");
    json_decref(bad);
}

/* ---- classes: opposite sides of four-sided areas take one count ---- */

static json_t *topo_text(const char *text)
{
    json_error_t je;
    json_t *t = json_loads(text, 0, &je);
    cr_assert_not_null(t, "%s", je.text);
    return t;
}

/* A 2 x 2 grid of rectangles: horizontal curves 1..6 (h(row, column) = 1 + 2 row + column, rows
 * 0..2), vertical 7..12 (v(row, column) = 7 + 3 row + column), areas 101 (bottom left), 102,
 * 103, 104 (top right); with `turns`, every corner turning 90 degrees. */
static json_t *grid(int turns)
{
    return topo_text(turns ?
        "{\"topology\": {\"curves\": [[1,1.0],[2,2.0],[3,1.2],[4,2.0],[5,1.1],[6,1.9],[7,0.5],"
        "[8,0.6],[9,0.5],[10,1.0],[11,1.0],[12,1.4]], \"surfaces\": [[101,[1,8,-3,-7]],"
        "[102,[2,9,-4,-8]],[103,[3,11,-5,-10]],[104,[4,12,-6,-11]]], \"turns\": [[101,[90,90,"
        "90,90]],[102,[90,90,90,90]],[103,[90,90,90,90]],[104,[90,90,90,90]]], \"groups\": {}}}"
        :
        "{\"topology\": {\"curves\": [[1,1.0],[2,2.0],[3,1.2],[4,2.0],[5,1.1],[6,1.9],[7,0.5],"
        "[8,0.6],[9,0.5],[10,1.0],[11,1.0],[12,1.4]], \"surfaces\": [[101,[1,8,-3,-7]],"
        "[102,[2,9,-4,-8]],[103,[3,11,-5,-10]],[104,[4,12,-6,-11]]], \"groups\": {}}}");
}

static const json_t *area_entry(const json_t *spec, size_t i)
{
    return json_array_get(json_object_get(json_object_get(spec, "areas"), "list"), i);
}

static int has_tag(const json_t *list, int tag)
{
    size_t i;
    const json_t *t;
    json_array_foreach(list, i, t)
        if (json_integer_value(t) == tag)
            return 1;
    return 0;
}

/* Every four-curve area of spec: opposite curves carry equal counts. */
static void assert_opposites_equal(const json_t *spec)
{
    size_t i;
    const json_t *a;
    json_array_foreach(json_object_get(json_object_get(spec, "areas"), "list"), i, a) {
        const json_t *c = json_object_get(a, "curves");
        if (json_array_size(c) != 4)
            continue;
        for (size_t k = 0; k < 2; k++)
            cr_assert_eq(json_integer_value(json_array_get(json_array_get(c, k), 1)),
                         json_integer_value(json_array_get(json_array_get(c, k + 2), 1)),
                         "surface %lld, sides %zu and %zu",
                         (long long)json_integer_value(json_object_get(a, "surface")), k, k + 2);
    }
}

Test(jobspec_area, a_grid_of_rectangles_matches_opposite_sides)
{
    struct rpc_error e;
    for (int turns = 0; turns < 2; turns++) {
        json_t *s = plan_at("{\"select\": \"each\", \"divisions\": \"matched\", "
                            "\"counts\": \"ceil\"}", grid(turns), 0.5, &e);
        cr_assert_not_null(s, "%s", e.message);
        /* one count per column of horizontals and per row of verticals: the fewest edges no
         * longer than S on the class's longest curve */
        for (int c = 1; c <= 5; c += 2)
            cr_assert_eq(nodes_of(s, c), 4, "curve %d: %ld", c, nodes_of(s, c)); /* 1.2 / 0.5 */
        for (int c = 2; c <= 6; c += 2)
            cr_assert_eq(nodes_of(s, c), 5, "curve %d: %ld", c, nodes_of(s, c)); /* 2.0 / 0.5 */
        for (int c = 7; c <= 9; c++)
            cr_assert_eq(nodes_of(s, c), 3, "curve %d", c);                      /* 0.6 / 0.5 */
        for (int c = 10; c <= 12; c++)
            cr_assert_eq(nodes_of(s, c), 4, "curve %d", c);                      /* 1.4 / 0.5 */
        assert_opposites_equal(s);
        const json_t *cl = json_object_get(json_object_get(s, "areas"), "classes");
        cr_assert_eq(json_array_size(cl), 4);
        cr_assert_null(json_object_get(area_entry(s, 0), "free"), "matched: nothing chosen");
        json_decref(s);
    }
    /* areas.size divides in S's place (the size a set meshes at): 1.2 / 0.25 */
    json_t *z = plan_at("{\"select\": \"each\", \"divisions\": \"matched\", \"size\": 0.25, "
                        "\"counts\": \"ceil\"}", grid(1), 0.5, &e);
    cr_assert_not_null(z, "%s", e.message);
    cr_assert_eq(nodes_of(z, 3), 6);
    cr_assert_eq(nodes_of(z, 1), 6);
    json_decref(z);
    json_t *bad = json_pack("{s:{s:s, s:i}}", "areas", "select", "each", "size", 0), *rest, *ar;
    cr_assert_eq(jobspec_area_split(bad, &rest, &ar, &e), -1);
    cr_assert_str_eq(e.field, "params.areas.size");
    json_decref(bad);
    /* the per-curve rules keep every curve alone: curves 1 and 3 of area 101 differ */
    json_t *s = plan_at("{\"select\": \"each\", \"divisions\": \"plan\", \"even\": false}",
                        grid(1), 0.5, &e);
    cr_assert_not_null(s, "%s", e.message);
    cr_assert_eq(nodes_of(s, 1), 3);
    cr_assert_eq(nodes_of(s, 3), 3); /* round(2.4) */
    cr_assert_eq(nodes_of(s, 8), 2); /* round(1.2): its opposite, 7, has round(1.0) */
    cr_assert_null(json_object_get(json_object_get(s, "areas"), "classes"));
    json_decref(s);
}

Test(jobspec_area, classes_are_chosen_by_their_first_area_and_waited_for)
{
    struct rpc_error e;
    json_t *s = plan_at("{\"select\": \"each\", \"divisions\": \"classes\"}", grid(1), 0.5, &e);
    cr_assert_not_null(s, "%s", e.message);
    assert_opposites_equal(s);
    const json_t *a0 = area_entry(s, 0), *a1 = area_entry(s, 1), *a3 = area_entry(s, 3);
    /* 101 chooses its column's and its row's class, every curve of each */
    cr_assert_eq(json_integer_value(json_object_get(a0, "wave")), 0);
    cr_assert_null(json_object_get(a0, "pending"));
    cr_assert_eq(json_array_size(json_object_get(a0, "free")), 4);
    cr_assert_eq(json_array_size(json_object_get(a0, "classes")), 2);
    const json_t *k = json_array_get(json_object_get(a0, "classes"), 0);
    cr_assert(has_tag(json_object_get(k, "curves"), 1) && has_tag(json_object_get(k, "curves"), 5),
              "the class lists curves of other areas too");
    cr_assert_eq(json_integer_value(json_object_get(k, "step")), 1, "a matched pair keeps parity");
    /* 102 chooses its column (2, 4) and takes row 0 from 101 */
    cr_assert_eq(json_integer_value(json_object_get(a1, "wave")), 1);
    cr_assert(json_is_true(json_object_get(a1, "pending")));
    cr_assert(has_tag(json_object_get(a1, "free"), 2) && has_tag(json_object_get(a1, "free"), 4));
    cr_assert(!has_tag(json_object_get(a1, "free"), 9), "row 0 is 101's");
    /* 104 chooses nothing: after 102 and 103 */
    cr_assert_eq(json_integer_value(json_object_get(a3, "wave")), 2);
    cr_assert_eq(json_array_size(json_object_get(a3, "free")), 0);
    /* the worker is told the classes it counts in, and they are in the key */
    json_t *child = jobspec_area_child(s, 0), *req = jobspec_area_request(child);
    cr_assert(json_equal(json_object_get(req, "classes"), json_object_get(a0, "classes")));
    json_t *plain = json_deep_copy(child);
    json_object_del(json_object_get(plain, "area"), "classes");
    cr_assert_neq(jobspec_area_key(child), jobspec_area_key(plain));
    json_decref(plain);
    json_decref(req);
    json_decref(child);
    json_decref(s);
}

Test(jobspec_area, a_curve_the_user_fixed_fixes_its_class)
{
    struct rpc_error e;
    json_t *s = plan_at("{\"select\": \"each\", \"divisions\": \"classes\", "
                        "\"curves\": {\"3\": 7}}", grid(1), 0.5, &e);
    cr_assert_not_null(s, "%s", e.message);
    cr_assert_eq(nodes_of(s, 1), 7);
    cr_assert_eq(nodes_of(s, 3), 7);
    cr_assert_eq(nodes_of(s, 5), 7);
    assert_opposites_equal(s);
    for (size_t i = 0; i < 4; i++)
        for (int c = 1; c <= 5; c += 2)
            cr_assert(!has_tag(json_object_get(area_entry(s, i), "free"), c),
                      "area %zu chooses the user's class", i);
    /* 103 chooses row 1 now that column 0 is nobody's: wave 0 too */
    cr_assert_eq(json_integer_value(json_object_get(area_entry(s, 2), "wave")), 0);
    json_decref(s);
}

Test(jobspec_area, a_ring_shares_one_radial_class)
{
    /* four areas around a square hole: inner 1..4 (length 1), outer 5..8 (3), radial 9..12
     * (1); area 201 + k is [inner k, radial k + 1, -outer k, -radial k] */
    struct rpc_error e;
    json_t *s = plan_at("{\"select\": \"each\", \"divisions\": \"classes\"}", topo_text(
        "{\"topology\": {\"curves\": [[1,1],[2,1],[3,1],[4,1],[5,3],[6,3],[7,3],[8,3],[9,1],"
        "[10,1],[11,1],[12,1]], \"surfaces\": [[201,[1,10,-5,-9]],[202,[2,11,-6,-10]],"
        "[203,[3,12,-7,-11]],[204,[4,9,-8,-12]]], \"groups\": {}}}"), 0.5, &e);
    cr_assert_not_null(s, "%s", e.message);
    for (int c = 1; c <= 8; c++)
        cr_assert_eq(nodes_of(s, c), 7, "curve %d", c);
    for (int c = 9; c <= 12; c++)
        cr_assert_eq(nodes_of(s, c), 3, "curve %d", c);
    cr_assert_eq(json_array_size(json_object_get(json_object_get(s, "areas"), "classes")), 5);
    /* 201 chooses the radials for the whole ring; the others their own inner/outer pair */
    for (size_t i = 1; i < 4; i++) {
        const json_t *a = area_entry(s, i);
        cr_assert_eq(json_integer_value(json_object_get(a, "wave")), 1);
        cr_assert_eq(json_array_size(json_object_get(a, "free")), 2);
    }
    json_decref(s);
}

Test(jobspec_area, a_triangle_is_made_even_without_unmatching_its_neighbour)
{
    /* triangle 301 (curves 1, 2, 3; three corners) beside rectangle 302 ([-3, 4, 5, 6]): 3 and
     * 5 are one class; the triangle's own curves are the user's, so its odd boundary takes
     * an edge on class {3, 5}, which keeps the rectangle matched */
    struct rpc_error e;
    const char *topo =
        "{\"topology\": {\"curves\": [[1,1.0],[2,0.5],[3,1.0],[4,2.0],[5,1.0],[6,2.0]], "
        "\"surfaces\": [[301,[1,2,3]],[302,[-3,4,5,6]]], \"turns\": [[301,[120,120,120]],"
        "[302,[90,90,90,90]]], \"groups\": {}}}";
    json_t *s = plan_at("{\"select\": \"each\", \"divisions\": \"classes\", "
                        "\"curves\": {\"1\": 3, \"2\": 2}}", topo_text(topo), 0.5, &e);
    cr_assert_not_null(s, "%s", e.message);
    cr_assert_eq(nodes_of(s, 3), 4);
    cr_assert_eq(nodes_of(s, 5), 4);
    cr_assert_eq(edges_of(s, 0) % 2, 0);
    cr_assert_eq(edges_of(s, 1) % 2, 0);
    assert_opposites_equal(s);
    /* the class flips the triangle: whoever chooses it keeps its parity (steps of two) */
    const json_t *k = json_array_get(json_object_get(area_entry(s, 0), "classes"), 0);
    cr_assert(has_tag(json_object_get(k, "curves"), 3));
    cr_assert_eq(json_integer_value(json_object_get(k, "step")), 2);
    json_decref(s);
    /* without turns a three-curve area is no rectangle either: parity only */
    s = plan_at("{\"select\": \"each\", \"divisions\": \"classes\"}", topo_text(
        "{\"topology\": {\"curves\": [[1,1.0],[2,0.5],[3,1.0]], \"surfaces\": "
        "[[301,[1,2,3]]], \"groups\": {}}}"), 0.5, &e);
    cr_assert_not_null(s, "%s", e.message);
    cr_assert_eq(edges_of(s, 0) % 2, 0);
    json_decref(s);
}

/* Area 401: bottom = curves 1 and 2 (straight on between them), right 3, top 4, left 5. */
static json_t *two_curve_side(void)
{
    return topo_text("{\"topology\": {\"curves\": [[1,0.6],[2,0.6],[3,1.0],[4,1.2],[5,1.0]], "
                     "\"surfaces\": [[401,[1,2,3,-4,-5]]], \"turns\": [[401,[0,90,90,90,90]]], "
                     "\"groups\": {}}}");
}

Test(jobspec_area, a_side_of_two_curves_is_matched_by_its_opposite)
{
    struct rpc_error e;
    json_t *s = plan_at("{\"select\": \"each\", \"divisions\": \"classes\"}", two_curve_side(),
                        0.5, &e);
    cr_assert_not_null(s, "%s", e.message);
    cr_assert_eq(nodes_of(s, 1) + nodes_of(s, 2) - 2, nodes_of(s, 4) - 1, "bottom = top");
    cr_assert_eq(nodes_of(s, 4), 5);
    cr_assert_eq(nodes_of(s, 3), nodes_of(s, 5));
    /* the sides of several curves keep those counts: only right and left are chosen */
    const json_t *f = json_object_get(area_entry(s, 0), "free");
    cr_assert_eq(json_array_size(f), 2);
    cr_assert(has_tag(f, 3) && has_tag(f, 5));
    json_decref(s);
}

/* The side of each boundary entry of area i's "mapped", -1 when it has none. */
static long mapped_side(const json_t *spec, size_t i, size_t entry)
{
    const json_t *m = json_object_get(area_entry(spec, i), "mapped");
    return m ? (long)json_integer_value(json_array_get(m, entry)) : -1;
}

Test(jobspec_area, four_sided_areas_carry_their_sides_for_a_structured_grid)
{
    struct rpc_error e;
    /* a side of two curves: its two entries are one side, the worker maps on four corners */
    json_t *s = plan_at("{\"select\": \"each\"}", two_curve_side(), 0.5, &e);
    cr_assert_not_null(s, "%s", e.message);
    cr_assert(json_is_true(json_object_get(json_object_get(s, "areas"), "mapped")));
    cr_assert_eq(json_array_size(json_object_get(area_entry(s, 0), "mapped")), 5);
    cr_assert_eq(mapped_side(s, 0, 0), mapped_side(s, 0, 1), "curves 1 and 2: one side");
    for (size_t k = 1; k < 4; k++)
        cr_assert_eq(mapped_side(s, 0, k + 1), (mapped_side(s, 0, 1) + (long)k) % 4);
    /* the worker's request and the clone key carry them: another mesh than the free one */
    json_t *child = jobspec_area_child(s, 0), *req = jobspec_area_request(child);
    cr_assert(json_equal(json_object_get(req, "mapped"),
                         json_object_get(area_entry(s, 0), "mapped")));
    long long key = jobspec_area_key(child);
    json_object_del(json_object_get(child, "area"), "mapped");
    cr_assert_neq(jobspec_area_key(child), key);
    json_decref(req);
    json_decref(child);
    json_decref(s);
    /* "mapped": false, or an area that is not four-sided: the free mesher only */
    s = plan_at("{\"select\": \"each\", \"mapped\": false}", grid(1), 0.5, &e);
    cr_assert_not_null(s, "%s", e.message);
    for (size_t i = 0; i < 4; i++)
        cr_assert_null(json_object_get(area_entry(s, i), "mapped"));
    json_decref(s);
    s = plan_at("{\"select\": \"each\"}", grid(1), 0.5, &e);
    cr_assert_not_null(s, "%s", e.message);
    for (size_t i = 0; i < 4; i++)
        cr_assert_eq(json_array_size(json_object_get(area_entry(s, i), "mapped")), 4);
    json_decref(s);
    s = plan_at("{\"select\": \"each\"}", topo_text(
        "{\"topology\": {\"curves\": [[1,1.0],[2,1.0],[3,1.0]], \"surfaces\": [[7,[1,2,3]]], "
        "\"turns\": [[7,[120,120,120]]], \"groups\": {}}}"), 0.5, &e);
    cr_assert_not_null(s, "%s", e.message);
    cr_assert_null(json_object_get(area_entry(s, 0), "mapped"));
    json_decref(s);
    json_t *bad = json_pack("{s:{s:s, s:i}}", "areas", "select", "each", "mapped", 1), *rest,
           *ar;
    cr_assert_eq(jobspec_area_split(bad, &rest, &ar, &e), -1);
    cr_assert_str_eq(e.field, "params.areas.mapped");
    json_decref(bad);
}

Test(jobspec_area, grid_counts_trade_cell_shape_against_element_count)
{
    /* two thin strips sharing curve 3 (101: 4.0 x 0.3, 102: 4.0 x 0.2); the long curves 1, 3,
     * 5 are one class, at S = 0.5 the fewest edges no longer than S are 8 of 0.5, but the
     * cells are then 0.5 x 0.3 and 0.5 x 0.2 */
    struct rpc_error e;
    const char *topo = "{\"topology\": {\"curves\": [[1,4.0],[2,0.3],[3,4.0],[4,0.3],[5,4.0],"
                       "[6,0.2],[7,0.2]], \"surfaces\": [[101,[1,2,-3,-4]],[102,[3,6,-5,-7]]], "
                       "\"turns\": [[101,[90,90,90,90]],[102,[90,90,90,90]]], \"groups\": {}}}";
    json_t *c = plan_at("{\"select\": \"each\", \"counts\": \"ceil\"}", topo_text(topo), 0.5,
                        &e);
    cr_assert_not_null(c, "%s", e.message);
    cr_assert_eq(nodes_of(c, 1), 9);
    cr_assert_eq(nodes_of(c, 2), 2);
    cr_assert_eq(nodes_of(c, 6), 2);
    json_t *g = plan_at("{\"select\": \"each\"}", topo_text(topo), 0.5, &e);
    cr_assert_not_null(g, "%s", e.message);
    cr_assert_str_eq(json_string_value(json_object_get(json_object_get(g, "areas"), "counts")),
                     "grid");
    /* more edges along the strip (never fewer than ceil's), one count for the whole class */
    cr_assert_gt(nodes_of(g, 1), 9, "%ld", nodes_of(g, 1));
    cr_assert_eq(nodes_of(g, 1), nodes_of(g, 3));
    cr_assert_eq(nodes_of(g, 3), nodes_of(g, 5));
    cr_assert_geq(nodes_of(g, 2), 2);
    cr_assert_geq(nodes_of(g, 6), 2);
    assert_opposites_equal(g);
    cr_assert_eq(edges_of(g, 0) % 2, 0);
    cr_assert_eq(edges_of(g, 1) % 2, 0);
    json_decref(c);
    json_decref(g);
    /* a class given by the user stays as given */
    g = plan_at("{\"select\": \"each\", \"curves\": {\"3\": 9}}", topo_text(topo), 0.5, &e);
    cr_assert_not_null(g, "%s", e.message);
    cr_assert_eq(nodes_of(g, 1), 9);
    cr_assert_eq(nodes_of(g, 5), 9);
    json_decref(g);
    json_t *bad = json_pack("{s:{s:s, s:s}}", "areas", "select", "each", "counts", "round"),
           *rest, *ar;
    cr_assert_eq(jobspec_area_split(bad, &rest, &ar, &e), -1);
    cr_assert_str_eq(e.field, "params.areas.counts");
    json_decref(bad);
}

/* A row of strips sharing their long sides (1.2 long): twelve 0.1 wide, then one 3.0 wide.
 * Long curves 100..113 (strip j between 100 + j and 101 + j), short ones 200 + j (bottom) and
 * 300 + j (top); area j + 1 is [200 + j, 101 + j, 300 + j, 100 + j]. */
static json_t *row_of_strips(void)
{
    json_t *curves = json_array(), *surfaces = json_array();
    for (int j = 0; j <= 13; j++)
        json_array_append_new(curves, json_pack("[i, f]", 100 + j, 1.2));
    for (int j = 0; j < 13; j++) {
        double w = j < 12 ? 0.1 : 3.0;
        json_array_append_new(curves, json_pack("[i, f]", 200 + j, w));
        json_array_append_new(curves, json_pack("[i, f]", 300 + j, w));
        json_array_append_new(surfaces, json_pack("[i, [i, i, i, i]]", j + 1, 200 + j, 101 + j,
                                                  300 + j, 100 + j));
    }
    return json_pack("{s:{s:o, s:o, s:{}}}", "topology", "curves", curves, "surfaces", surfaces,
                     "groups");
}

Test(jobspec_area, transitions_split_a_row_where_a_strip_carries_one)
{
    struct rpc_error e;
    /* one count for the row: the wide strip's few cells win the area-weighted model */
    json_t *s = plan_at("{\"select\": \"each\"}", row_of_strips(), 0.3, &e);
    cr_assert_not_null(s, "%s", e.message);
    for (size_t i = 0; i < 13; i++) {
        cr_expect_null(json_object_get(area_entry(s, i), "transition"));
        cr_expect_eq(nodes_of(s, 100 + (int)i), nodes_of(s, 101 + (int)i));
    }
    cr_expect_null(json_object_get(json_object_get(s, "areas"), "transitions"));
    json_decref(s);
    /* with transitions: the thin strips take finer cells, one strip changes the count by an
     * even number (so every boundary stays even), the class split */
    s = plan_at("{\"select\": \"each\", \"transitions\": true}", row_of_strips(), 0.3, &e);
    cr_assert_not_null(s, "%s", e.message);
    cr_expect(json_is_true(json_object_get(json_object_get(s, "areas"), "transitions")));
    size_t carriers = 0;
    for (size_t i = 0; i < 13; i++) {
        long a = nodes_of(s, 100 + (int)i), b = nodes_of(s, 101 + (int)i);
        int t = json_is_true(json_object_get(area_entry(s, i), "transition"));
        carriers += t;
        cr_expect_eq(t, a != b, "area %zu: %ld and %ld nodes, transition %d", i + 1, a, b, t);
        cr_expect_eq((a - b) % 2, 0);
        cr_expect_lt(labs(a - b), 5);
        cr_expect_eq(edges_of(s, i) % 2, 0);
    }
    cr_expect_geq(carriers, 1);
    cr_expect_gt(nodes_of(s, 100), nodes_of(s, 113), "the thin strips finer than the wide one");
    /* the worker is asked for it, and the clone key tells the two meshes apart */
    size_t t = 0;
    while (t < 13 && !json_is_true(json_object_get(area_entry(s, t), "transition")))
        t++;
    cr_assert_lt(t, 13);
    json_t *child = jobspec_area_child(s, t), *req = jobspec_area_request(child);
    cr_expect(json_is_true(json_object_get(req, "transition")));
    long long key = jobspec_area_key(child);
    json_object_del(json_object_get(child, "area"), "transition");
    cr_expect_neq(key, jobspec_area_key(child));
    json_decref(req);
    json_decref(child);
    json_decref(s);
    /* the option is a boolean */
    json_t *params = json_loads("{\"areas\": {\"select\": \"each\", \"transitions\": 1}}", 0,
                                NULL), *rest = NULL, *areas = NULL;
    cr_expect_eq(jobspec_area_split(params, &rest, &areas, &e), -1);
    cr_expect(strstr(e.message, "transitions"), "%s", e.message);
    json_decref(params);
}
