/* jobspec_area_split.c: transitions in an area job's plan (jobspec_area_int.h,
 * plan_transitions): a class of long sides that a row of strips shares is split where a strip
 * would rather carry a structured transition (mesh/mesh_transition.h) than hold its
 * neighbours to its own count. Pure: a flat model of each strip, scored by the metric.
 */
#include "jobspec_area_int.h"

#include <math.h>
#include <stdlib.h>

#include "../mesh/mesh.h"
#include "../mesh/mesh_transition.h"
#include "../mesh/metric.h"
#include "jobspec_area.h"

#define TRANSITION_MAX_K 2 /* a strip's long sides at most 2 k edges apart */

static double length_of(const struct plan *p, const struct plan_area *a, int s)
{
    double l = 0;
    for (size_t k = 0; k < a->ncurves; k++)
        l += a->side[k] == s ? p->curves[a->curves[k]].length : 0;
    return l;
}

int plan_area_transition(const struct plan *p, const struct plan_area *a)
{
    if (!a->side)
        return 0;
    long e[4];
    for (int s = 0; s < 4; s++)
        e[s] = plan_side_edges(p, a, s);
    return (e[0] == e[2] && e[1] != e[3] &&
            mesh_transition_fits(e[0], e[1] < e[3] ? e[1] : e[3], e[1] < e[3] ? e[3] : e[1])) ||
           (e[1] == e[3] && e[0] != e[2] &&
            mesh_transition_fits(e[1], e[0] < e[2] ? e[0] : e[2], e[0] < e[2] ? e[2] : e[0]));
}

/* The metric's total on a flat w x l rectangle meshed with m edges across and nf and nm along
 * its two long sides (a grid when they are equal, else the transition); INFINITY when it
 * cannot be built. */
static double flat_score(long m, long nf, long nm, double w, double l,
                         const struct metric_settings *ms)
{
    struct mesh mesh;
    struct mesh_transition t = {0};
    struct metric_stats st;
    struct metric_score sc;
    double total = INFINITY;
    double *run[4];
    long len[4] = {m, m, nf, nm};
    int ok = 1;

    mesh_init(&mesh);
    for (int k = 0; k < 4; k++)
        run[k] = malloc(2 * (size_t)(len[k] + 1) * sizeof *run[k]);
    for (int k = 0; k < 4; k++)
        ok &= run[k] != NULL;
    for (long i = 0; ok && i <= m; i++) {
        run[MT_BOTTOM][2 * i] = run[MT_TOP][2 * i] = w * (double)i / (double)m;
        run[MT_BOTTOM][2 * i + 1] = 0, run[MT_TOP][2 * i + 1] = l;
    }
    for (int k = MT_FEW; ok && k <= MT_MANY; k++)
        for (long i = 0; i <= len[k]; i++) {
            run[k][2 * i] = k == MT_FEW ? 0 : w;
            run[k][2 * i + 1] = l * (double)i / (double)len[k];
        }
    if (ok && nf == nm) { /* a grid: the nodes row by row */
        for (long j = 0; ok && j <= nf; j++)
            for (long i = 0; ok && i <= m; i++)
                ok = mesh_add_node(&mesh, (uint64_t)(j * (m + 1) + i + 1),
                                   w * (double)i / (double)m, l * (double)j / (double)nf, 0) >= 0;
        for (long j = 0; ok && j < nf; j++)
            for (long i = 0; ok && i < m; i++) {
                uint32_t q[4] = {(uint32_t)(j * (m + 1) + i), (uint32_t)(j * (m + 1) + i + 1),
                                 (uint32_t)((j + 1) * (m + 1) + i + 1),
                                 (uint32_t)((j + 1) * (m + 1) + i)};
                ok = mesh_add_elem(&mesh, MESH_GMSH_QUAD4, 0, 1, q) == 0;
            }
    } else if (ok && mesh_transition_build(&t, run[MT_BOTTOM], run[MT_TOP], run[MT_FEW],
                                           run[MT_MANY], m, nf, nm) == 0) {
        for (size_t id = 0; ok && id < t.nboundary + t.ninterior; id++) {
            const double *uv = NULL;
            for (int k = 0; !uv && id < t.nboundary && k < 4; k++)
                for (long i = 0; !uv && i <= len[k]; i++)
                    if (mesh_transition_id(&t, (enum mesh_transition_run)k, i) == id)
                        uv = &run[k][2 * i];
            if (id >= t.nboundary)
                uv = &t.uv[2 * (id - t.nboundary)];
            ok = uv && mesh_add_node(&mesh, id + 1, uv[0], uv[1], 0) >= 0;
        }
        for (size_t q = 0; ok && q < t.nquads; q++) {
            uint32_t n[4];
            for (int v = 0; v < 4; v++)
                n[v] = (uint32_t)t.quads[4 * q + v];
            ok = mesh_add_elem(&mesh, MESH_GMSH_QUAD4, 0, 1, n) == 0;
        }
    } else {
        ok = 0;
    }
    if (ok && metric_measure(&mesh, ms->max_edge, &st) == 0) {
        metric_score(&st, ms, &sc);
        total = sc.total;
    }
    mesh_transition_free(&t);
    mesh_free(&mesh);
    for (int k = 0; k < 4; k++)
        free(run[k]);
    return total;
}

/* One strip of a row: area `area`, whose sides s and s + 2 are curves `a` and `b` of the
 * class being split. */
struct link {
    size_t area, a, b;
    int s;
};

/* The cost of a strip with da and db edges on its long sides: plan_grid_cost's model, and for
 * a transition that of the grid at the mean count plus what the metric says the transition
 * costs more than that grid, both flat, weighted by the strip's size. */
static double strip_cost(struct plan *p, const struct link *k, long da, long db,
                         const struct metric_settings *ms)
{
    struct plan_curve *ca = &p->curves[k->a], *cb = &p->curves[k->b];
    const struct plan_area *a = &p->areas[k->area];
    long keep_a = ca->divisions, keep_b = cb->divisions, mean = (da + db) / 2;
    double cost;
    ca->divisions = cb->divisions = mean;
    cost = plan_grid_cost(p, a, ms);
    if (da != db) {
        long m = plan_side_edges(p, a, (k->s + 1) % 4);
        double w = (length_of(p, a, (k->s + 1) % 4) + length_of(p, a, (k->s + 3) % 4)) / 2;
        double l = (ca->length + cb->length) / 2;
        double ft = flat_score(m, da < db ? da : db, da < db ? db : da, w, l, ms);
        double fg = flat_score(m, mean, mean, w, l, ms);
        cost = m == plan_side_edges(p, a, (k->s + 3) % 4) && isfinite(ft) && isfinite(fg)
                   ? cost + (ft - fg) * w * l
                   : INFINITY;
    }
    ca->divisions = keep_a;
    cb->divisions = keep_b;
    return cost;
}

/* Class k's strips as a path of curves: the curves in order in path[0..n), the strips between
 * them in links[0..n - 1). 0, or -1 when the class is not one path of strips (a cycle, a
 * branch, a strip with both pairs in it). */
static int class_path(const struct plan *p, size_t k, size_t *path, size_t *n,
                      struct link *links, size_t nmax)
{
    size_t nl = 0, nc = 0;
    struct link *all = links;
    for (size_t c = 0; c < p->ncurves; c++)
        nc += p->curves[c].cls == k;
    if (nc < 2 || nc > nmax)
        return -1;
    /* the strips, unordered, into the end of links' room */
    struct link *found = all + nmax;
    for (size_t i = 0; i < p->nareas; i++) {
        const struct plan_area *a = &p->areas[i];
        int pairs = 0;
        for (int s = 0; a->side && s < 2; s++) {
            long e = plan_single_entry(a, s), f = plan_single_entry(a, s + 2);
            if (e < 0 || f < 0 || p->curves[a->curves[e]].cls != k ||
                p->curves[a->curves[f]].cls != k)
                continue;
            if (++pairs > 1 || nl == nmax || a->curves[e] == a->curves[f])
                return -1;
            found[nl++] = (struct link){i, a->curves[e], a->curves[f], s};
        }
    }
    if (nl != nc - 1)
        return -1;
    /* an end: a curve in one strip */
    size_t start = (size_t)-1;
    for (size_t c = 0; c < p->ncurves && start == (size_t)-1; c++) {
        size_t deg = 0;
        for (size_t j = 0; j < nl; j++)
            deg += found[j].a == c || found[j].b == c;
        if (p->curves[c].cls == k && deg == 1)
            start = c;
    }
    if (start == (size_t)-1)
        return -1;
    path[0] = start;
    *n = 1;
    for (size_t step = 0; step < nl; step++) {
        size_t at = path[*n - 1], j, next = (size_t)-1;
        for (j = 0; j < nl; j++)
            if ((found[j].a == at || found[j].b == at) && found[j].area != (size_t)-1) {
                next = found[j].a == at ? found[j].b : found[j].a;
                break;
            }
        if (next == (size_t)-1)
            return -1;
        links[step] = found[j];
        if (links[step].a != at) { /* oriented along the path */
            links[step].a = at;
            links[step].b = next;
        }
        found[j].area = (size_t)-1;
        path[(*n)++] = next;
    }
    return 0;
}

int plan_transitions(struct plan *p, const struct metric_settings *ms)
{
    size_t nmax = p->ncurves + 1;
    size_t *path = malloc(nmax * sizeof *path);
    struct link *links = malloc(2 * nmax * sizeof *links);
    int rc = -1;
    if (!path || !links)
        goto out;
    size_t nclasses = p->nclasses;
    for (size_t k = 0; k < nclasses; k++) {
        size_t n = 0;
        if (p->classes[k].locked || p->classes[k].fixed ||
            class_path(p, k, path, &n, links, nmax) != 0)
            continue;
        /* the counts it may take: from the fewest edges no longer than S to twice that, of
         * the parity it has (changes by two keep every area's boundary as even as it is) */
        double longest = 0;
        for (size_t i = 0; i < n; i++)
            if (p->curves[path[i]].length > longest)
                longest = p->curves[path[i]].length;
        long now = p->curves[path[0]].divisions, lo = (long)ceil(longest / p->size - 1e-9);
        if (lo < 1)
            lo = 1;
        long hi = 2 * lo > now ? 2 * lo : now;
        if ((lo - now) % 2)
            lo++;
        if (hi < lo)
            continue;
        size_t nd = (size_t)((hi - lo) / 2 + 1);
        double *v = malloc(n * nd * sizeof *v);
        size_t *from = malloc(n * nd * sizeof *from);
        if (!v || !from) {
            free(v);
            free(from);
            goto out;
        }
        /* Viterbi along the path: v[i][d] the least cost of strips 0..i-1 with curve i at
         * count lo + 2 d */
        for (size_t d = 0; d < nd; d++)
            v[d] = 0, from[d] = d;
        for (size_t i = 1; i < n; i++)
            for (size_t d = 0; d < nd; d++) {
                v[i * nd + d] = INFINITY;
                from[i * nd + d] = d;
                for (size_t e = d > TRANSITION_MAX_K ? d - TRANSITION_MAX_K : 0;
                     e < nd && e <= d + TRANSITION_MAX_K; e++) {
                    if (!isfinite(v[(i - 1) * nd + e]))
                        continue;
                    double c = v[(i - 1) * nd + e] +
                               strip_cost(p, &links[i - 1], lo + 2 * (long)e, lo + 2 * (long)d,
                                          ms);
                    if (c < v[i * nd + d] - 1e-12) {
                        v[i * nd + d] = c;
                        from[i * nd + d] = e;
                    }
                }
            }
        size_t best = 0;
        for (size_t d = 1; d < nd; d++)
            if (v[(n - 1) * nd + d] < v[(n - 1) * nd + best])
                best = d;
        int split = 0;
        if (isfinite(v[(n - 1) * nd + best])) {
            for (size_t i = n; i-- > 0;) {
                long d = lo + 2 * (long)best;
                split |= i > 0 && d != lo + 2 * (long)from[i * nd + best];
                p->curves[path[i]].divisions = d;
                best = i > 0 ? from[i * nd + best] : best;
            }
        }
        free(v);
        free(from);
        /* a split class: each curve a class of its own, with the count the path gave it */
        if (split) {
            struct plan_class *cl = realloc(p->classes, (p->nclasses + n + 1) * sizeof *cl);
            if (!cl)
                goto out;
            p->classes = cl;
            for (size_t i = 1; i < n; i++) {
                p->classes[p->nclasses] = p->classes[k];
                p->curves[path[i]].cls = p->nclasses++;
            }
        }
    }
    rc = 0;
out:
    free(path);
    free(links);
    return rc;
}
