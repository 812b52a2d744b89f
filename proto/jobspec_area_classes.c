/* jobspec_area_classes.c: the interval assignment of an area job's plan (jobspec_area_int.h):
 * which curves must take one node count so that every four-sided area can be a structured
 * grid (opposite sides equal), the even-boundary rule over those classes, and which area
 * chooses each class's count. Pure: the model only through the worker's topology.
 */
#include "jobspec_area_int.h"

#include <math.h>
#include <stdlib.h>

#include "../mesh/metric.h"
#include "jobspec_area.h"

/* A vertex whose boundary turns by this much or more (degrees) is a corner: an interior angle
 * of 135 degrees or less. */
#define CORNER_TURN 45

long plan_area_edges(const struct plan *p, const struct plan_area *a)
{
    long n = 0;
    for (size_t k = 0; k < a->ncurves; k++)
        n += p->curves[a->curves[k]].divisions;
    return n;
}

/* ---- sides ---- */

/* The turns of surface s in the topology's "turns" (one per boundary entry), or NULL. */
static const json_t *turns_of(const json_t *turns, int s, size_t n)
{
    size_t i;
    const json_t *t;
    json_array_foreach(turns, i, t)
        if (json_integer_value(json_array_get(t, 0)) == s)
            return json_array_size(json_array_get(t, 1)) == n ? json_array_get(t, 1) : NULL;
    return NULL;
}

/* Area a's sides: entry k's side in a->side (allocated), or a->side NULL when a is not
 * four-sided: its corners are the vertices turning by CORNER_TURN or more, and a boundary
 * with an unknown turn (another loop, a degenerate curve) has no sides. Without turns for it
 * four curves are four sides. 0, or -1 out of memory. */
static int area_sides(struct plan_area *a, const json_t *turns)
{
    const json_t *t = turns_of(turns, a->surface, a->ncurves);
    size_t corner[4], nc = 0;
    if (!t) {
        if (a->ncurves != 4 || json_array_size(turns))
            return 0;
        corner[0] = 0, corner[1] = 1, corner[2] = 2, corner[3] = 3, nc = 4;
    } else {
        for (size_t k = 0; k < a->ncurves; k++) {
            const json_t *v = json_array_get(t, k);
            if (!json_is_number(v))
                return 0;
            if (json_number_value(v) >= CORNER_TURN && nc++ < 4)
                corner[nc - 1] = k;
        }
        if (nc != 4)
            return 0;
    }
    if (!(a->side = malloc(a->ncurves * sizeof *a->side)))
        return -1;
    /* the vertex at the end of entry corner[s] closes side s; entries after it open s + 1 */
    for (size_t k = 0; k < a->ncurves; k++) {
        int s = 0;
        while (s < 4 && !(k <= corner[s] && (s == 0 || k > corner[s - 1])))
            s++;
        a->side[k] = s == 4 ? 0 : s; /* past the last corner: the first side, wrapped */
    }
    return 0;
}

long plan_single_entry(const struct plan_area *a, int s)
{
    long e = -1;
    for (size_t k = 0; k < a->ncurves; k++)
        if (a->side[k] == s) {
            if (e >= 0)
                return -1;
            e = (long)k;
        }
    return e;
}

long plan_side_edges(const struct plan *p, const struct plan_area *a, int s)
{
    long n = 0;
    for (size_t k = 0; k < a->ncurves; k++)
        n += a->side[k] == s ? p->curves[a->curves[k]].divisions : 0;
    return n;
}

/* ---- classes ---- */

static size_t find(size_t *up, size_t c)
{
    while (up[c] != c)
        c = up[c] = up[up[c]];
    return c;
}

/* A side of several curves is matched to its opposite by changing one curve no other area
 * uses and no other curve is classed with: on the side with fewer edges if it has one (more
 * edges, never longer ones), else on the other while it keeps one edge. */
static void match_sums(struct plan *p, const size_t *members)
{
    for (size_t i = 0; i < p->nareas; i++) {
        struct plan_area *a = &p->areas[i];
        for (int s = 0; a->side && s < 2; s++) {
            long d = plan_side_edges(p, a, s + 2) - plan_side_edges(p, a, s);
            for (int pass = 0; d != 0 && pass < 2; pass++) {
                int want = (d > 0) == (pass == 0) ? s : s + 2; /* the side to change */
                long by = want == s ? d : -d;
                for (size_t k = 0; k < a->ncurves; k++) {
                    struct plan_curve *c = &p->curves[a->curves[k]];
                    if (a->side[k] != want || c->locked || c->users != 1 ||
                        members[c->cls] != 1 || c->divisions + by < 1)
                        continue;
                    c->divisions += by;
                    d = 0;
                    break;
                }
            }
        }
    }
}

int plan_classes(struct plan *p, const json_t *turns, int match)
{
    size_t *up = malloc((p->ncurves + 1) * sizeof *up);
    size_t *root = malloc((p->ncurves + 1) * sizeof *root);
    size_t *members = calloc(p->ncurves + 1, sizeof *members);
    double *longest = calloc(p->ncurves + 1, sizeof *longest);
    int rc = -1;

    if (!up || !root || !members || !longest)
        goto out;
    for (size_t c = 0; c < p->ncurves; c++)
        up[c] = c;
    for (size_t i = 0; match && i < p->nareas; i++) {
        struct plan_area *a = &p->areas[i];
        if (area_sides(a, turns) < 0)
            goto out;
        for (int s = 0; a->side && s < 2; s++) {
            long e = plan_single_entry(a, s), f = plan_single_entry(a, s + 2);
            if (e >= 0 && f >= 0)
                up[find(up, a->curves[e])] = find(up, a->curves[f]);
        }
    }
    /* classes numbered in curve order */
    p->nclasses = 0;
    for (size_t c = 0; c < p->ncurves; c++)
        root[c] = (size_t)-1;
    for (size_t c = 0; c < p->ncurves; c++) {
        size_t r = find(up, c);
        if (root[r] == (size_t)-1)
            root[r] = p->nclasses++;
        p->curves[c].cls = root[r];
    }
    if (!(p->classes = calloc(p->nclasses + 1, sizeof *p->classes)))
        goto out;
    for (size_t k = 0; k < p->nclasses; k++)
        p->classes[k] = (struct plan_class){.owner = -1, .step = 1};
    /* a class with a user's count takes it (the first one's, in curve order) */
    long *given = malloc((p->nclasses + 1) * sizeof *given);
    if (!given)
        goto out;
    for (size_t k = 0; k < p->nclasses; k++)
        given[k] = 0;
    for (size_t c = 0; c < p->ncurves; c++) {
        struct plan_curve *pc = &p->curves[c];
        members[pc->cls]++;
        if (pc->length > longest[pc->cls])
            longest[pc->cls] = pc->length;
        if (pc->locked && !p->classes[pc->cls].locked) {
            p->classes[pc->cls].locked = 1;
            given[pc->cls] = pc->divisions;
        }
    }
    for (size_t c = 0; match && c < p->ncurves; c++) {
        struct plan_curve *pc = &p->curves[c];
        double d = ceil(longest[pc->cls] / p->size - 1e-9);
        if (pc->locked)
            continue;
        pc->divisions = p->classes[pc->cls].locked ? given[pc->cls]
                        : d < 1                    ? 1
                        : d > JOBSPEC_AREA_MAX_NODES - 1 ? JOBSPEC_AREA_MAX_NODES - 1
                                                         : (long)d;
    }
    free(given);
    if (match)
        match_sums(p, members);
    /* a side of several curves and its opposite keep the plan's counts */
    for (size_t i = 0; i < p->nareas; i++) {
        const struct plan_area *a = &p->areas[i];
        for (int s = 0; a->side && s < 2; s++)
            if (plan_single_entry(a, s) < 0 || plan_single_entry(a, s + 2) < 0)
                for (size_t k = 0; k < a->ncurves; k++)
                    if (a->side[k] == s || a->side[k] == s + 2)
                        p->classes[p->curves[a->curves[k]].cls].fixed = 1;
    }
    rc = 0;
out:
    free(up);
    free(root);
    free(members);
    free(longest);
    return rc;
}

/* ---- the even-boundary rule over classes ---- */

/* How many of area a's boundary entries are of class k. */
static size_t uses(const struct plan *p, const struct plan_area *a, size_t k)
{
    size_t n = 0;
    for (size_t e = 0; e < a->ncurves; e++)
        n += p->curves[a->curves[e]].cls == k;
    return n;
}

/* The areas one more edge on every curve of class k turns odd or even (those using it an odd
 * number of times): *n of them, the first two in *x, *y. */
static void flips(const struct plan *p, size_t k, size_t *n, size_t *x, size_t *y)
{
    *n = 0;
    for (size_t i = 0; i < p->nareas && *n < 3; i++)
        if (uses(p, &p->areas[i], k) % 2) {
            if (*n == 0)
                *x = i;
            else if (*n == 1)
                *y = i;
            ++*n;
        }
}

static int changeable(const struct plan *p, size_t k)
{
    return !p->classes[k].locked && !p->classes[k].fixed;
}

/* A class of area a whose change flips a alone (a curve of its own, or a class only a uses
 * oddly): the one with the longest edges, whose extra edge changes least. -1 when none. */
static long own_class(const struct plan *p, size_t a)
{
    long best = -1;
    double best_edge = 0;
    for (size_t e = 0; e < p->areas[a].ncurves; e++) {
        const struct plan_curve *c = &p->curves[p->areas[a].curves[e]];
        size_t n, x = 0, y = 0;
        if (!changeable(p, c->cls))
            continue;
        flips(p, c->cls, &n, &x, &y);
        if (n == 1 && x == a && (best < 0 || c->length / (double)c->divisions > best_edge)) {
            best = (long)c->cls;
            best_edge = c->length / (double)c->divisions;
        }
    }
    return best;
}

static void bump(struct plan *p, size_t k)
{
    for (size_t c = 0; c < p->ncurves; c++)
        p->curves[c].divisions += p->curves[c].cls == k;
}

/* Breadth first over classes that flip two areas, to the nearest area that is odd too or has
 * a class of its own, then one more edge on every class of the path (and on that own class):
 * the areas in between flip twice, so only the two ends change parity. */
int plan_make_even(struct plan *p, size_t odd)
{
    long *via_area = malloc(p->nareas * sizeof *via_area);
    long *via_class = malloc(p->nareas * sizeof *via_class);
    size_t *queue = malloc(p->nareas * sizeof *queue), head = 0, tail = 0;
    long found = -1, own = -1;
    int rc = -1;

    if (!via_area || !via_class || !queue)
        goto out;
    for (size_t i = 0; i < p->nareas; i++)
        via_area[i] = via_class[i] = -2;
    via_area[odd] = -1;
    queue[tail++] = odd;
    while (head < tail && found < 0) {
        size_t a = queue[head++];
        if (a != odd && plan_area_edges(p, &p->areas[a]) % 2) {
            found = (long)a;
            break;
        }
        if ((own = own_class(p, a)) >= 0) {
            found = (long)a;
            break;
        }
        for (size_t e = 0; e < p->areas[a].ncurves; e++) {
            size_t k = p->curves[p->areas[a].curves[e]].cls, n, x = 0, y = 0;
            if (!changeable(p, k))
                continue;
            flips(p, k, &n, &x, &y);
            size_t b = x == a ? y : x;
            if (n == 2 && (x == a || y == a) && via_area[b] == -2) {
                via_area[b] = (long)a;
                via_class[b] = (long)k;
                queue[tail++] = b;
            }
        }
    }
    if (found < 0) {
        rc = 1;
        goto out;
    }
    if (own >= 0)
        bump(p, (size_t)own);
    for (long a = found; via_area[a] >= 0; a = via_area[a])
        bump(p, (size_t)via_class[a]);
    rc = 0;
out:
    free(via_area);
    free(via_class);
    free(queue);
    return rc;
}

/* ---- counts for structured grids ---- */

/* The terms of the metric (mesh/metric.h) that the counts of a four-sided area decide when it
 * is meshed as the structured grid of its sides (its element shapes, angles and curvature are
 * the surface's): the aspect ratio of its cells, eq. (3)'s element count, eq. (5)'s pattern
 * (on a grid only the four corners miss it) and the oversize share (every cell along a side
 * whose edges are longer than the limit). Weighted like the metric, times the area's size. */
double plan_grid_cost(const struct plan *p, const struct plan_area *a,
                      const struct metric_settings *ms)
{
    double len[4] = {0, 0, 0, 0}, longest[4] = {0, 0, 0, 0};
    long n[4] = {0, 0, 0, 0};
    for (size_t k = 0; k < a->ncurves; k++) {
        const struct plan_curve *c = &p->curves[a->curves[k]];
        len[a->side[k]] += c->length;
        n[a->side[k]] += c->divisions;
        if (c->length / (double)c->divisions > longest[a->side[k]])
            longest[a->side[k]] = c->length / (double)c->divisions;
    }
    double u = (len[0] + len[2]) / 2, v = (len[1] + len[3]) / 2, area = u * v;
    double nu = (double)(n[0] > n[2] ? n[0] : n[2]), nv = (double)(n[1] > n[3] ? n[1] : n[3]);
    if (!(area > 0) || nu < 1 || nv < 1)
        return 0;
    double du = u / nu, dv = v / nv, ar = du > dv ? du / dv : dv / du;
    double typ = ms->typical.aspect_ratio_mean > 1 ? ms->typical.aspect_ratio_mean : 1.5;
    double cost = ms->weights.quality * (ar - 1) / (typ - 1) +
                  ms->weights.pattern * 4 / ((nu + 1) * (nv + 1));
    if (ms->size > 0)
        cost += ms->weights.count * nu * nv * ms->size * ms->size / area;
    if (ms->max_edge > 0) {
        double over = 0;
        for (int s = 0; s < 4; s++)
            if (longest[s] > ms->max_edge)
                over += s % 2 ? nu : nv;
        cost += ms->weights.oversize * (over > nu * nv ? 1 : over / (nu * nv));
    }
    return cost * area;
}

/* The summed plan_grid_cost of the four-sided areas that use class k. */
static double class_cost(const struct plan *p, size_t k, const struct metric_settings *ms)
{
    double sum = 0;
    for (size_t i = 0; i < p->nareas; i++)
        if (p->areas[i].side && uses(p, &p->areas[i], k))
            sum += plan_grid_cost(p, &p->areas[i], ms);
    return sum;
}

static void set_class(struct plan *p, size_t k, long d)
{
    for (size_t c = 0; c < p->ncurves; c++)
        if (p->curves[c].cls == k)
            p->curves[c].divisions = d;
}

void plan_grid_counts(struct plan *p, const struct metric_settings *ms)
{
    long *floor_ = malloc((p->nclasses + 1) * sizeof *floor_);
    if (!floor_)
        return; /* the plan's counts stand */
    for (size_t k = 0; k < p->nclasses; k++)
        floor_[k] = 0;
    for (size_t c = 0; c < p->ncurves; c++)
        if (floor_[p->curves[c].cls] == 0)
            floor_[p->curves[c].cls] = p->curves[c].divisions;
    /* coordinate descent: each class in turn takes the count, from the plan's (the fewest
     * edges no longer than S) to twice that, that its grids cost least at; a few sweeps */
    for (int sweep = 0; sweep < 4; sweep++) {
        int moved = 0;
        for (size_t k = 0; k < p->nclasses; k++) {
            if (!changeable(p, k))
                continue;
            long now = 0, best = 0;
            for (size_t c = 0; c < p->ncurves && !now; c++)
                if (p->curves[c].cls == k)
                    now = p->curves[c].divisions;
            double best_cost = INFINITY;
            for (long d = floor_[k]; d <= 2 * floor_[k] && d < JOBSPEC_AREA_MAX_NODES; d++) {
                set_class(p, k, d);
                double cost = class_cost(p, k, ms);
                if (cost < best_cost - 1e-12) {
                    best_cost = cost;
                    best = d;
                }
            }
            set_class(p, k, best);
            moved |= best != now;
        }
        if (!moved)
            break;
    }
    free(floor_);
}

/* ---- who chooses ---- */

void plan_owners(struct plan *p, int even)
{
    for (size_t k = 0; k < p->nclasses; k++) {
        size_t n, x, y;
        flips(p, k, &n, &x, &y);
        p->classes[k].step = even && n > 0 ? 2 : 1;
        p->classes[k].owner = -1;
    }
    for (size_t i = 0; i < p->nareas; i++) {
        struct plan_area *a = &p->areas[i];
        a->wave = 0;
        for (size_t e = 0; e < a->ncurves; e++) {
            struct plan_class *k = &p->classes[p->curves[a->curves[e]].cls];
            if (!changeable(p, p->curves[a->curves[e]].cls))
                continue;
            if (k->owner < 0)
                k->owner = (long)i;
            else if (k->owner != (long)i && p->areas[k->owner].wave + 1 > a->wave)
                a->wave = p->areas[k->owner].wave + 1;
        }
    }
}

static json_t *class_curves(const struct plan *p, size_t k)
{
    json_t *out = json_array();
    for (size_t c = 0; out && c < p->ncurves; c++)
        if (p->curves[c].cls == k && json_array_append_new(out, json_integer(p->curves[c].tag)))
            return json_decref(out), (json_t *)NULL;
    return out;
}

json_t *plan_owned_classes(const struct plan *p, size_t i)
{
    json_t *out = json_array();
    for (size_t k = 0; out && k < p->nclasses; k++) {
        json_t *curves = p->classes[k].owner == (long)i ? class_curves(p, k) : NULL;
        if (p->classes[k].owner == (long)i &&
            (!curves || json_array_append_new(out, json_pack("{s:o, s:i}", "curves", curves,
                                                             "step", p->classes[k].step)))) {
            json_decref(out);
            return NULL;
        }
    }
    return out;
}

int plan_classes_out(const struct plan *p, json_t *areas)
{
    json_t *out = json_array();
    for (size_t k = 0; out && k < p->nclasses; k++) {
        json_t *curves = class_curves(p, k);
        long nodes = 0;
        for (size_t c = 0; c < p->ncurves; c++)
            if (p->curves[c].cls == k && (!nodes || !p->curves[c].locked))
                nodes = p->curves[c].divisions + 1;
        long o = p->classes[k].owner;
        if (!curves || json_array_append_new(
                           out, json_pack("{s:o, s:I, s:i, s:o}", "curves", curves, "nodes",
                                          (json_int_t)nodes, "step", p->classes[k].step,
                                          "surface", o >= 0 ? json_integer(p->areas[o].surface)
                                                            : json_null())) != 0) {
            json_decref(out);
            return -1;
        }
    }
    return out ? json_object_set_new(areas, "classes", out) : -1;
}
