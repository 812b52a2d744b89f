/* jobspec_area_int.h: the phase-1 plan's tables, shared by proto/jobspec_area.c (the areas,
 * the spec it writes) and proto/jobspec_area_classes.c (which curves take one count, the
 * even-boundary rule, who chooses what). Not a public interface. */
#ifndef PROTO_JOBSPEC_AREA_INT_H
#define PROTO_JOBSPEC_AREA_INT_H

#include <stddef.h>

#include <jansson.h>

struct plan_curve {
    int tag;
    double length;
    long divisions; /* edges: nodes - 1 */
    int locked;     /* the user gave its count */
    int users;      /* boundary entries of selected areas naming it */
    size_t cls;     /* its class: the curves that take one count */
};

/* Curves that take one count: opposite sides of four-sided areas, joined (or each curve
 * alone where the plan does not match sides). */
struct plan_class {
    int locked; /* a curve of it has the user's count */
    int fixed;  /* on a side of several curves, or opposite one: the plan's count, chosen
                 * by no area */
    long owner; /* the area that chooses its count, -1: none */
    int step;   /* 1, or 2 when changing it by one would make some area's boundary odd */
};

struct plan_area {
    int surface;
    const json_t *name; /* owned */
    size_t *curves;     /* indices into the curve table, one per boundary entry */
    size_t ncurves;
    int *side;          /* each entry's side 0..3 when the area is four-sided, else NULL */
    int wave; /* areas of one wave share no curve; wave w starts once waves < w ended */
};

struct plan {
    struct plan_curve *curves;
    size_t ncurves;
    struct plan_area *areas;
    size_t nareas;
    struct plan_class *classes;
    size_t nclasses;
    double size; /* metric.size */
};

/* The classes. With `match`, the sides of every four-sided area (its corners from `turns`,
 * the topology's, borrowed, may be NULL: then four curves are four sides) are found, opposite
 * sides of one curve each join one class, and every class not holding a user's count gets
 * max(1, ceil(L / S)) edges, L its longest curve; sides of several curves are matched by one
 * of their own curves where one is. Without, every curve is a class of its own and keeps its
 * count. 0, or -1 out of memory. */
int plan_classes(struct plan *p, const json_t *turns, int match);

struct metric_settings;

/* With matched classes and structured grids: every class that may change (not given, not on a
 * side of several curves) takes the count, from the plan's up to twice it, at which the
 * four-sided areas using it cost least under a model of the metric `ms` on their structured
 * grids (cell aspect ratio, element count, pattern, oversize, weighted by area), classes in
 * turn until none moves. Never fewer edges than the plan's, so never longer ones. */
void plan_grid_counts(struct plan *p, const struct metric_settings *ms);

/* The model of the metric on four-sided area a's structured grid (plan_grid_counts), times
 * its size: lower is better. */
double plan_grid_cost(const struct plan *p, const struct plan_area *a,
                      const struct metric_settings *ms);

/* After the grid counts and the even rule: every class that may change and is one path of
 * strips (four-sided areas whose opposite sides are its curves, e.g. a row of strips sharing
 * their long sides) gets a count per curve, from the plan's fewest edges no longer than S up
 * to twice that and of the class's parity, at which its strips cost least, where a strip whose
 * long sides differ (by 2 or 4 edges) costs the grid model at the mean count plus what the
 * metric scores its structured transition (mesh/mesh_transition.h) above the grid of that
 * mean, both on a flat rectangle of the strip's size. A class whose curves end with different
 * counts is split, one class per curve. 0, or -1 out of memory. */
int plan_transitions(struct plan *p, const struct metric_settings *ms);

/* Whether four-sided area a has one pair of opposite sides equal and the other an even
 * number of edges apart that a transition takes (mesh_transition_fits). */
int plan_area_transition(const struct plan *p, const struct plan_area *a);

/* The even-boundary rule for area `odd` (its boundary has an odd number of edges): 0 made
 * even, 1 no class may change, -1 out of memory. */
int plan_make_even(struct plan *p, size_t odd);

/* Boundary edges of area a. */
long plan_area_edges(const struct plan *p, const struct plan_area *a);

/* Of a four-sided area a: the one boundary entry of side s (-1 when the side has several
 * curves), and the edges of side s. */
long plan_single_entry(const struct plan_area *a, int s);
long plan_side_edges(const struct plan *p, const struct plan_area *a, int s);

/* With matched classes, who chooses each: the first area in list order that uses it (not a
 * locked or fixed class), its step, and each area's wave: 0, or one past the latest wave of
 * the areas that choose its other classes. */
void plan_owners(struct plan *p, int even);

/* The classes area i chooses, [{"curves": [curve tag, ...], "step": 1 | 2}, ...] (the
 * worker's area.classes; new reference, NULL out of memory). */
json_t *plan_owned_classes(const struct plan *p, size_t i);

/* Writes every class into spec.areas (`areas`) as "classes": [{"curves", "nodes", "step",
 * "surface": the surface that chooses it or null}, ...]. 0, or -1 out of memory. */
int plan_classes_out(const struct plan *p, json_t *areas);

#endif
