/* jobspec_area.c: "areas" of job.submit and the phase-1 plan of an area job
 * (proto/jobspec_area.h): which surfaces are areas, and how many nodes every curve they share
 * gets, before any of them is optimized. Not here: running the areas (daemon/sched_area.c).
 */
#include "jobspec_area.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../mesh/metric.h"
#include "../mesh/metric_json.h"
#include "../util/sha256.h"
#include "jobspec_area_int.h"

#define FIELD "params.areas"

static int select_check(const json_t *sel, struct rpc_error *e)
{
    size_t i;
    json_t *v;
    if (json_is_string(sel) && !strcmp(json_string_value(sel), "each"))
        return 0;
    if (!json_is_array(sel) || json_array_size(sel) == 0 ||
        json_array_size(sel) > JOBSPEC_AREA_MAX)
        return rpc_error_set(e, RPC_INVALID_PARAMS, FIELD,
                             FIELD ": expected \"each\" or a list of 1..%d surface tags and "
                             "physical surface names", JOBSPEC_AREA_MAX);
    json_array_foreach(sel, i, v) {
        if (!(json_is_integer(v) && json_integer_value(v) > 0) &&
            !(json_is_string(v) && json_string_length(v) > 0))
            return rpc_error_set(e, RPC_INVALID_PARAMS, FIELD,
                                 FIELD "[%zu]: expected a surface tag (> 0) or a physical "
                                 "surface name", i);
    }
    return 0;
}

int jobspec_area_split(const json_t *params, json_t **job_params, json_t **areas,
                       struct rpc_error *e)
{
    const json_t *a = json_object_get(params, "areas");
    json_t *norm, *sel, *curves, *even, *divisions = NULL, *size = NULL, *mapped = NULL, *v;
    json_t *counts = NULL, *transitions = NULL;
    const char *k;

    *areas = NULL;
    *job_params = NULL;
    if (!a) {
        *job_params = json_incref((json_t *)params);
        return 0;
    }
    if (json_is_object(a)) {
        json_object_foreach((json_t *)a, k, v)
            if (strcmp(k, "select") && strcmp(k, "curves") && strcmp(k, "even") &&
                strcmp(k, "divisions") && strcmp(k, "size") && strcmp(k, "mapped") &&
                strcmp(k, "counts") && strcmp(k, "transitions"))
                return rpc_error_set(e, RPC_INVALID_PARAMS, FIELD,
                                     FIELD ": unknown field '%s'", k);
        sel = json_object_get(a, "select");
        curves = json_object_get(a, "curves");
        even = json_object_get(a, "even");
        divisions = json_object_get(a, "divisions");
        size = json_object_get(a, "size");
        mapped = json_object_get(a, "mapped");
        counts = json_object_get(a, "counts");
        transitions = json_object_get(a, "transitions");
    } else {
        sel = (json_t *)a;
        curves = even = NULL;
    }
    if (select_check(sel, e) < 0)
        return -1;
    if (curves && !json_is_object(curves))
        return rpc_error_set(e, RPC_INVALID_PARAMS, FIELD ".curves",
                             FIELD ".curves: expected {\"<curve tag>\": nodes, ...}");
    json_object_foreach(curves, k, v) {
        char *end;
        long tag = strtol(k, &end, 10);
        if (!*k || *end || tag <= 0 || !json_is_integer(v) || json_integer_value(v) < 2 ||
            json_integer_value(v) > JOBSPEC_AREA_MAX_NODES)
            return rpc_error_set(e, RPC_INVALID_PARAMS, FIELD ".curves",
                                 FIELD ".curves.%s: expected a curve tag mapped to 2..%d nodes",
                                 k, JOBSPEC_AREA_MAX_NODES);
    }
    if (even && !json_is_boolean(even))
        return rpc_error_set(e, RPC_INVALID_PARAMS, FIELD ".even",
                             FIELD ".even: expected true or false");
    if (mapped && !json_is_boolean(mapped))
        return rpc_error_set(e, RPC_INVALID_PARAMS, FIELD ".mapped",
                             FIELD ".mapped: expected true or false");
    if (transitions && !json_is_boolean(transitions))
        return rpc_error_set(e, RPC_INVALID_PARAMS, FIELD ".transitions",
                             FIELD ".transitions: expected true or false");
    if (counts && !(json_is_string(counts) && (!strcmp(json_string_value(counts), "grid") ||
                                               !strcmp(json_string_value(counts), "ceil"))))
        return rpc_error_set(e, RPC_INVALID_PARAMS, FIELD ".counts",
                             FIELD ".counts: expected \"grid\" or \"ceil\"");
    if (divisions && !(json_is_string(divisions) &&
                       (!strcmp(json_string_value(divisions), "areas") ||
                        !strcmp(json_string_value(divisions), "classes") ||
                        !strcmp(json_string_value(divisions), "matched") ||
                        !strcmp(json_string_value(divisions), "plan"))))
        return rpc_error_set(e, RPC_INVALID_PARAMS, FIELD ".divisions",
                             FIELD ".divisions: expected \"classes\", \"matched\", \"areas\" "
                             "or \"plan\"");
    if (size && !(json_is_number(size) && json_number_value(size) > 0 &&
                  json_number_value(size) < 1e21))
        return rpc_error_set(e, RPC_INVALID_PARAMS, FIELD ".size",
                             FIELD ".size: expected a positive number (the size the plan "
                             "divides curves by; metric.size when absent)");
    norm = json_pack("{s:O, s:o, s:b, s:s, s:b, s:s}", "select", sel, "curves",
                     curves ? json_deep_copy(curves) : json_object(), "even",
                     even ? json_is_true(even) : 1, "divisions",
                     divisions ? json_string_value(divisions) : "matched", "mapped",
                     mapped ? json_is_true(mapped) : 1, "counts",
                     counts ? json_string_value(counts) : "grid");
    if (norm && size)
        json_object_set_new(norm, "size", json_real(json_number_value(size)));
    /* only when asked: the normalized form of every other job stays as it was */
    if (norm && json_is_true(transitions) &&
        json_object_set_new(norm, "transitions", json_true()) != 0) {
        json_decref(norm);
        norm = NULL;
    }
    *job_params = json_deep_copy(params);
    if (!norm || !*job_params) {
        json_decref(norm);
        json_decref(*job_params);
        *job_params = NULL;
        return rpc_error_set(e, RPC_INTERNAL_ERROR, NULL, "out of memory");
    }
    json_object_del(*job_params, "areas");
    *areas = norm;
    return 0;
}

int jobspec_area_attach(json_t *spec, json_t *areas, struct rpc_error *e)
{
    size_t i;
    json_t *v;
    double size = json_number_value(json_object_get(json_object_get(spec, "metric"), "size"));
    int rc = -1;

    if (!(size > 0))
        rpc_error_set(e, RPC_INVALID_PARAMS, "params.metric.size",
                      FIELD ": an area job needs metric.size, the target size its curves are "
                      "divided by");
    else if (json_object_get(spec, "study"))
        rpc_error_set(e, RPC_INVALID_PARAMS, FIELD, FIELD ": a study cannot be an area job");
    else
        rc = 0;
    json_array_foreach(json_object_get(spec, "variables"), i, v)
        if (rc == 0 && !strcmp(json_string_value(json_object_get(v, "name")) ?: "",
                               "Mesh.SubdivisionAlgorithm"))
            rc = rpc_error_set(e, RPC_INVALID_PARAMS, FIELD,
                               FIELD ": Mesh.SubdivisionAlgorithm splits boundary edges, so "
                               "neighbouring areas would disagree on shared curves: fix it");
    if (rc == 0 && json_object_set_new(spec, "areas", areas) == 0)
        return 0;
    if (rc == 0)
        rpc_error_set(e, RPC_INTERNAL_ERROR, NULL, "out of memory");
    else
        json_decref(areas);
    return -1;
}

/* ---- phase 1 ---- */

static void plan_free(struct plan *p)
{
    for (size_t i = 0; i < p->nareas; i++) {
        free(p->areas[i].curves);
        free(p->areas[i].side);
    }
    free(p->areas);
    free(p->classes);
    free(p->curves);
}

static long curve_index(const struct plan *p, int tag)
{
    for (size_t i = 0; i < p->ncurves; i++)
        if (p->curves[i].tag == tag)
            return (long)i;
    return -1;
}

/* Whether areas a and b share a curve. */
static int adjacent(const struct plan_area *a, const struct plan_area *b)
{
    for (size_t k = 0; k < a->ncurves; k++)
        for (size_t m = 0; m < b->ncurves; m++)
            if (a->curves[k] == b->curves[m])
                return 1;
    return 0;
}

/* The waves (greedy colouring in list order): each area the first wave none of its earlier
 * neighbours is in. */
static void plan_waves(struct plan *p)
{
    for (size_t i = 0; i < p->nareas; i++) {
        int w = 0, clash = 1;
        while (clash) {
            clash = 0;
            for (size_t k = 0; k < i && !clash; k++)
                clash = p->areas[k].wave == w && adjacent(&p->areas[i], &p->areas[k]);
            w += clash;
        }
        p->areas[i].wave = w;
    }
}

/* Whether area i chooses curve c's count: the user did not give it, and every other area
 * that uses it comes in a later wave. */
static int chooses(const struct plan *p, size_t i, size_t c)
{
    if (p->curves[c].locked)
        return 0;
    for (size_t k = 0; k < p->nareas; k++)
        if (k != i && p->areas[k].wave <= p->areas[i].wave) {
            for (size_t m = 0; m < p->areas[k].ncurves; m++)
                if (p->areas[k].curves[m] == c)
                    return 0;
        }
    return 1;
}

/* The areas spec.areas.select names, in its order, each surface once. */
static int plan_select(struct plan *p, const json_t *select, const json_t *surfaces,
                       const json_t *groups, struct rpc_error *e)
{
    size_t cap = json_array_size(surfaces), i, k;
    json_t *v, *s = NULL;
    int *tags = calloc(cap ? cap : 1, sizeof *tags);
    size_t ntags = 0;

    if (!tags)
        return rpc_error_set(e, RPC_INTERNAL_ERROR, NULL, "out of memory");
    if (json_is_string(select)) {
        json_array_foreach(surfaces, i, s)
            tags[ntags++] = (int)json_integer_value(json_array_get(s, 0));
    } else {
        json_array_foreach(select, i, v) {
            json_t *members = json_is_string(v) ? json_object_get(groups, json_string_value(v))
                                                : NULL;
            json_t *one = json_is_integer(v) ? json_pack("[O]", v) : NULL;
            json_t *list = members ? members : one, *m;
            int known = 1;
            size_t j;
            if (!list) {
                free(tags);
                return rpc_error_set(e, RPC_INVALID_PARAMS, FIELD,
                                     FIELD "[%zu]: the model has no physical surface named "
                                     "'%s'", i, json_string_value(v));
            }
            json_array_foreach(list, j, m) {
                int t = (int)json_integer_value(m);
                known = 0;
                json_array_foreach(surfaces, k, s)
                    if (json_integer_value(json_array_get(s, 0)) == t)
                        known = 1;
                if (!known)
                    break;
                for (k = 0; k < ntags && tags[k] != t; k++)
                    ;
                if (k == ntags && ntags < cap)
                    tags[ntags++] = t;
            }
            json_decref(one);
            if (!known) {
                free(tags);
                return rpc_error_set(e, RPC_INVALID_PARAMS, FIELD,
                                     FIELD "[%zu]: the model has no surface %lld", i,
                                     (long long)json_integer_value(v));
            }
        }
    }
    if (ntags > JOBSPEC_AREA_MAX) {
        free(tags);
        return rpc_error_set(e, RPC_INVALID_PARAMS, FIELD, FIELD ": %zu areas, more than %d",
                             ntags, JOBSPEC_AREA_MAX);
    }
    p->areas = calloc(ntags ? ntags : 1, sizeof *p->areas);
    if (!p->areas) {
        free(tags);
        return rpc_error_set(e, RPC_INTERNAL_ERROR, NULL, "out of memory");
    }
    for (i = 0; i < ntags; i++) {
        json_array_foreach(surfaces, k, s)
            if (json_integer_value(json_array_get(s, 0)) == tags[i])
                break;
        struct plan_area *a = &p->areas[p->nareas++];
        json_t *bnd = json_array_get(s, 1), *c;
        size_t j;
        const char *gname;
        json_t *members;
        a->surface = tags[i];
        a->curves = calloc(json_array_size(bnd) + 1, sizeof *a->curves);
        if (!a->curves) {
            free(tags);
            return rpc_error_set(e, RPC_INTERNAL_ERROR, NULL, "out of memory");
        }
        json_array_foreach(bnd, j, c) {
            long ci = curve_index(p, abs((int)json_integer_value(c)));
            if (ci < 0) {
                free(tags);
                return rpc_error_set(e, RPC_INVALID_PARAMS, FIELD, FIELD ": the model's "
                                     "topology names curve %lld, which it does not list",
                                     (long long)json_integer_value(c));
            }
            a->curves[a->ncurves++] = (size_t)ci;
            p->curves[ci].users++;
        }
        /* Its name: a group of it alone, else the first group that holds it. */
        const char *best = NULL;
        json_object_foreach((json_t *)groups, gname, members) {
            size_t m;
            json_t *t;
            json_array_foreach(members, m, t)
                if (json_integer_value(t) == a->surface)
                    break;
            if (m == json_array_size(members))
                continue;
            if (json_array_size(members) == 1) {
                best = gname;
                break;
            }
            if (!best)
                best = gname;
        }
        a->name = json_string(best ? best : "");
    }
    free(tags);
    return 0;
}

/* Area a's side of each boundary entry, [0..3, ...] (new reference, NULL out of memory). */
static json_t *area_sides_json(const struct plan_area *a)
{
    json_t *out = json_array();
    for (size_t k = 0; out && k < a->ncurves; k++)
        if (json_array_append_new(out, json_integer(a->side[k])) != 0) {
            json_decref(out);
            return NULL;
        }
    return out;
}

int jobspec_area_plan(json_t *spec, const json_t *inspection, struct rpc_error *e)
{
    json_t *areas = json_object_get(spec, "areas");
    const json_t *topo = json_object_get(inspection, "topology");
    const json_t *curves = json_object_get(topo, "curves"), *over;
    double size = json_number_value(json_object_get(json_object_get(spec, "metric"), "size"));
    struct plan p = {0};
    json_t *c, *list = NULL, *counts = NULL;
    size_t i, k;
    int rc = -1;

    if (!areas)
        return 0;
    if (!json_is_array(curves) || !json_is_array(json_object_get(topo, "surfaces")))
        return rpc_error_set(e, RPC_INVALID_PARAMS, FIELD,
                             FIELD ": the adapter did not report the model's topology (an "
                             "adapter without area support, or a model too large to report)");
    over = json_object_get(areas, "curves");
    /* the plan's divisor: areas.size when given (e.g. the size a global set meshes at) */
    double divisor = json_is_number(json_object_get(areas, "size"))
                         ? json_number_value(json_object_get(areas, "size")) : size;
    p.curves = calloc(json_array_size(curves) + 1, sizeof *p.curves);
    if (!p.curves)
        return rpc_error_set(e, RPC_INTERNAL_ERROR, NULL, "out of memory");
    json_array_foreach(curves, i, c) {
        struct plan_curve *pc = &p.curves[p.ncurves++];
        char key[24];
        pc->tag = (int)json_integer_value(json_array_get(c, 0));
        pc->length = json_number_value(json_array_get(c, 1));
        /* paper eq. (3)'s S: a curve of length L gets edges of about S */
        double d = round(pc->length / divisor);
        pc->divisions = d < 1 ? 1 : d > JOBSPEC_AREA_MAX_NODES - 1 ? JOBSPEC_AREA_MAX_NODES - 1
                                                                  : (long)d;
        snprintf(key, sizeof key, "%d", pc->tag);
        if (json_object_get(over, key)) {
            pc->divisions = (long)json_integer_value(json_object_get(over, key)) - 1;
            pc->locked = 1;
        }
    }
    if (plan_select(&p, json_object_get(areas, "select"),
                    json_object_get(topo, "surfaces"), json_object_get(topo, "groups"), e) < 0)
        goto out;
    const char *div = json_string_value(json_object_get(areas, "divisions")) ?: "";
    int by_areas = !strcmp(div, "areas"), by_classes = !strcmp(div, "classes");
    int even = json_is_true(json_object_get(areas, "even"));
    int mapped = json_is_true(json_object_get(areas, "mapped"));
    p.size = divisor;
    if (plan_classes(&p, json_object_get(topo, "turns"),
                     by_classes || !strcmp(div, "matched")) < 0) {
        rpc_error_set(e, RPC_INTERNAL_ERROR, NULL, "out of memory");
        goto out;
    }
    int grid = mapped && !strcmp(div, "matched") &&
               !strcmp(json_string_value(json_object_get(areas, "counts")) ?: "", "grid");
    int transitions = grid && json_is_true(json_object_get(areas, "transitions"));
    struct metric_settings ms;
    char merr[256];
    metric_settings_default(&ms);
    metric_settings_from_json(json_object_get(spec, "metric"), &ms, merr, sizeof merr);
    if (grid)
        plan_grid_counts(&p, &ms);
    for (i = 0; even && i < p.nareas; i++)
        if (plan_area_edges(&p, &p.areas[i]) % 2) {
            int r = plan_make_even(&p, i);
            if (r < 0) {
                rpc_error_set(e, RPC_INTERNAL_ERROR, NULL, "out of memory");
                goto out;
            }
            if (r > 0) {
                rpc_error_set(e, RPC_INVALID_PARAMS, FIELD,
                              FIELD ": surface %d has an odd number of boundary edges and "
                              "no curve whose count may change (given in areas.curves): "
                              "change one, or set areas.even to false", p.areas[i].surface);
                goto out;
            }
        }
    if (transitions && plan_transitions(&p, &ms) != 0) {
        rpc_error_set(e, RPC_INTERNAL_ERROR, NULL, "out of memory");
        goto out;
    }
    if (by_areas)
        plan_waves(&p);
    if (by_classes)
        plan_owners(&p, even);
    if ((by_classes || !strcmp(div, "matched")) && plan_classes_out(&p, areas) != 0) {
        rpc_error_set(e, RPC_INTERNAL_ERROR, NULL, "out of memory");
        goto out;
    }
    list = json_array();
    counts = json_object();
    for (i = 0; list && counts && i < p.nareas; i++) {
        json_t *ac = json_array(), *free_ = json_array();
        json_t *owned = by_classes ? plan_owned_classes(&p, i) : json_array();
        for (k = 0; (by_areas || by_classes) && free_ && k < p.areas[i].ncurves; k++) {
            int tag = p.curves[p.areas[i].curves[k]].tag;
            size_t m;
            json_t *t;
            json_array_foreach(free_, m, t)
                if (json_integer_value(t) == tag)
                    break;
            if (m == json_array_size(free_) &&
                (by_areas ? chooses(&p, i, p.areas[i].curves[k])
                          : p.classes[p.curves[p.areas[i].curves[k]].cls].owner == (long)i))
                json_array_append_new(free_, json_integer(tag));
        }
        for (k = 0; ac && k < p.areas[i].ncurves; k++) {
            const struct plan_curve *pc = &p.curves[p.areas[i].curves[k]];
            char key[24];
            snprintf(key, sizeof key, "%d", pc->tag);
            json_array_append_new(ac, json_pack("[i, I]", pc->tag,
                                                (json_int_t)(pc->divisions + 1)));
            json_object_set_new(counts, key, json_integer((json_int_t)(pc->divisions + 1)));
        }
        json_t *item = ac && free_ ? json_pack("{s:i, s:o, s:o}", "surface", p.areas[i].surface,
                                                "name", json_incref((json_t *)p.areas[i].name),
                                                "curves", ac)
                                   : (json_decref(ac), (json_t *)NULL);
        ac = NULL;
        /* The lever of jobspec_area.h: its own curves, and whose counts it waits for. */
        if (item && by_classes && (!owned || json_object_set(item, "classes", owned) != 0)) {
            json_decref(item);
            item = NULL;
        }
        json_decref(owned);
        if (item && (by_areas || by_classes) &&
            (json_object_set_new(item, "free", json_incref(free_)) != 0 ||
             json_object_set_new(item, "wave", json_integer(p.areas[i].wave)) != 0 ||
             json_object_set_new(item, "size", json_real(size)) != 0 ||
             json_object_set(item, "even", json_object_get(areas, "even")) != 0 ||
             (p.areas[i].wave > 0 && json_object_set_new(item, "pending", json_true()) != 0))) {
            json_decref(item);
            item = NULL;
        }
        json_decref(free_);
        /* a four-sided area's sides, for the structured grid where they match */
        if (item && mapped && p.areas[i].side &&
            json_object_set_new(item, "mapped", area_sides_json(&p.areas[i])) != 0) {
            json_decref(item);
            item = NULL;
        }
        /* and a strip whose long sides differ: the structured transition */
        if (item && transitions && plan_area_transition(&p, &p.areas[i]) &&
            json_object_set_new(item, "transition", json_true()) != 0) {
            json_decref(item);
            item = NULL;
        }
        if (!item || json_array_append_new(list, item) != 0)
            break;
    }
    if (!list || !counts || json_array_size(list) != p.nareas ||
        json_object_set_new(areas, "list", list) != 0) {
        list = NULL;
        rpc_error_set(e, RPC_INTERNAL_ERROR, NULL, "out of memory");
        goto out;
    }
    list = NULL;
    json_object_set_new(areas, "curves", counts);
    counts = NULL;
    rc = 0;
out:
    for (i = 0; i < p.nareas; i++)
        json_decref((json_t *)p.areas[i].name);
    json_decref(list);
    json_decref(counts);
    plan_free(&p);
    return rc;
}

size_t jobspec_area_count(const json_t *spec)
{
    return json_array_size(json_object_get(json_object_get(spec, "areas"), "list"));
}

json_t *jobspec_area_child(const json_t *spec, size_t i)
{
    json_t *a = json_array_get(json_object_get(json_object_get(spec, "areas"), "list"), i);
    json_t *child;
    if (!a || !(child = json_deep_copy(spec)))
        return NULL;
    json_object_del(child, "areas");
    if (json_object_set_new(child, "area", json_deep_copy(a)) != 0) {
        json_decref(child);
        return NULL;
    }
    return child;
}

long long jobspec_area_key(const json_t *spec)
{
    const json_t *a = json_object_get(spec, "area");
    json_t *what;
    char *text;
    uint8_t d[32];
    long long k = 0;
    if (!a)
        return -1;
    what = json_pack("{s:O, s:O}", "surface", json_object_get(a, "surface"), "curves",
                     json_object_get(a, "curves"));
    /* Curves the area divides by its own size: the rule's inputs decide the mesh too (a plan
     * without them keeps the key it always had). */
    if (what && json_array_size(json_object_get(a, "free")))
        json_object_set_new(what, "free",
                            json_pack("[O, O, O]", json_object_get(a, "free"),
                                      json_object_get(a, "size"), json_object_get(a, "even")));
    /* the sides a structured grid is mapped on (another mesh where they match) */
    if (what && json_object_get(a, "mapped"))
        json_object_set(what, "mapped", json_object_get(a, "mapped"));
    /* a transition instead of the free mesher on sides that differ */
    if (what && json_is_true(json_object_get(a, "transition")))
        json_object_set_new(what, "transition", json_true());
    /* and the classes those curves are counted in (another rule: ceil over the class) */
    if (what && json_array_size(json_object_get(a, "classes")))
        json_object_set(what, "classes", json_object_get(a, "classes"));
    text = what ? json_dumps(what, JSON_COMPACT | JSON_SORT_KEYS) : NULL;
    json_decref(what);
    if (!text)
        return -1;
    struct sha256 h;
    sha256_init(&h);
    sha256_update(&h, text, strlen(text));
    sha256_final(&h, d);
    free(text);
    for (int b = 0; b < 6; b++)
        k = (k << 8) | d[b];
    return k & ((1LL << 52) - 1);
}

json_t *jobspec_area_request(const json_t *spec)
{
    const json_t *a = json_object_get(spec, "area");
    json_t *r = json_pack("{s:O, s:O}", "surface", json_object_get(a, "surface"), "curves",
                          json_object_get(a, "curves"));
    if (r && json_array_size(json_object_get(a, "free")) &&
        json_object_update_new(r, json_pack("{s:O, s:O, s:O}", "free", json_object_get(a, "free"),
                                        "size", json_object_get(a, "size"), "even",
                                        json_object_get(a, "even"))) != 0) {
        json_decref(r);
        return NULL;
    }
    if (r && json_object_get(a, "mapped") &&
        json_object_set(r, "mapped", json_object_get(a, "mapped")) != 0) {
        json_decref(r);
        return NULL;
    }
    if (r && json_is_true(json_object_get(a, "transition")) &&
        json_object_set_new(r, "transition", json_true()) != 0) {
        json_decref(r);
        return NULL;
    }
    if (r && json_array_size(json_object_get(a, "classes")) &&
        json_object_set(r, "classes", json_object_get(a, "classes")) != 0) {
        json_decref(r);
        return NULL;
    }
    return r;
}

int jobspec_area_pending(const json_t *spec)
{
    return json_is_true(json_object_get(json_object_get(spec, "area"), "pending"));
}
