/* adapter.h: what a mesher adapter provides to the worker loop (adapters/worker*.c).
 *
 * A worker binary is adapters/worker*.c (the stdin/stdout JSON-lines protocol, geometry cache,
 * limits, scoring with mesh/metric) linked with exactly one adapter that exports `adapter_ops`.
 * What the adapter declares here (name, formats, script check, parameter space, recommended
 * variables, start designs) reaches the daemon only through the worker's describe answer. The
 * adapter only turns (geometry, parameter values) into a struct mesh; it never scores and never
 * writes to stdout (stdout is the protocol channel; logs go to stderr).
 *
 * Process model (adapters/PROTOCOL.md, "Process model and determinism"): init() runs in the
 * worker; load() runs in the geometry's own process, sandboxed (adapters/sandbox.h: no programs,
 * writes only below $TMPDIR, which is that process's folder) and under the memory limit, and
 * its result lives as long as that process; mesh() runs in a child forked from it for that one
 * evaluation, under the memory limit and the timeout, and the child exits afterwards (or, for
 * the requests an adapter declares `reusable`, serves the next such request after its
 * reuse_reset). So load() and mesh() may change global state freely (options, a generated
 * mesh) and never need to undo it, a crash inside them costs only that geometry or that evaluation, and unload() is only
 * for callers that load in-process (the benchmark).
 */
#ifndef ADAPTERS_ADAPTER_H
#define ADAPTERS_ADAPTER_H

#include <errno.h>
#include <stddef.h>

#include <jansson.h>

#include "../mesh/mesh.h"

/* mesh()'s code for a failure the sandbox explains (the geometry's fault). Not -EPERM, which
 * is -1: what most failures return. */
#define ADAPTER_EREFUSED (-EACCES)

enum adapter_param_type { PARAM_REAL, PARAM_INT, PARAM_CATEGORICAL, PARAM_BOOL };

/* One tunable parameter of the mesher. For PARAM_CATEGORICAL `values` lists the allowed numeric
 * values (e.g. Gmsh algorithm numbers); `def` is the mesher's own default. `relative` marks a
 * length that a request may give as a fraction of the job's target size S (the paper's ESIZE). */
struct adapter_param {
    const char *name;
    enum adapter_param_type type;
    double min, max;
    const double *values;
    size_t nvalues;
    double def;
    int relative;
    const char *meaning;
    /* Categorical values a request may ask for that stay out of the default search space (Gmsh's
     * Mesh.Algorithm 8, which crashes Debian's build); describe lists them as "also_accepted".
     * Optional: NULL / 0. */
    const double *extra_values;
    size_t nextra;
};

struct adapter_ops {
    const char *name;
    /* Writes the mesher's version ("4.8.4") into buf. */
    void (*version)(char *buf, size_t len);
    /* The parameter space (borrowed, static or valid for the process lifetime). */
    const struct adapter_param *(*space)(size_t *n);
    /* Loads a geometry file once; *handle is the adapter's own (freed with unload). Returns 0 or
     * a negative code with a message naming the file and what was wrong. */
    int (*load)(const char *path, void **handle, char *err, size_t errlen);
    void (*unload)(void *handle);
    /* Meshes a loaded geometry with `params` (object of name -> number; every parameter the
     * space lists is present, already validated and with relative sizes resolved). Fills `out`
     * (initialised by the caller). Returns 0 or a negative code with a message;
     * ADAPTER_EREFUSED says the sandbox refused what the geometry made the mesher try (the
     * failure's cause is then the geometry, not the parameters). */
    int (*mesh)(void *handle, json_t *params, struct mesh *out, char *err, size_t errlen);
    /* Optional (NULL if unused): called once at start-up with the command-line arguments the
     * worker loop did not consume (argv[0] is the program), before version() or space(). The
     * exec adapter reads its --config here. Returns 0 or a negative code with a message; the
     * worker then exits with status 2. */
    int (*init)(int argc, char **argv, char *err, size_t errlen);
    /* Optional (NULL if none): the design variables a job gets when it names none, as a JSON
     * array in job.submit's variable form (proto/PROTOCOL.md), e.g. narrower ranges that are
     * worth searching and sizes relative to the target size. Describe passes it on. */
    const char *recommended;
    /* Optional (NULL if none): start designs, parameter sets that measured well across parts,
     * as a JSON array of objects {parameter: value} in the form job.submit's "fixed" takes
     * (a relative length as {"relative": r}, a fraction of the job's target size S). A job of
     * the guided preset tries them in generation 1 right after the mesher's defaults and its
     * warm starts: a meta-learned initial design ("Initializing Bayesian Hyperparameter
     * Optimization via Meta-Learning"). Describe passes on those the space takes. */
    const char *starts;
    /* Optional (NULL for adapters that run no program): the one program an evaluation may
     * start, as its path and (in *fd) a descriptor opened at init, which the sandbox lets
     * through execveat(fd, "", ..., AT_EMPTY_PATH) and Landlock's execute right (exec.c). */
    const char *(*program)(int *fd);
    /* The geometry formats the adapter reads, as file extensions without the dot, lowercase
     * ("geo", "step"): a NULL-terminated list (borrowed, valid for the process lifetime; after
     * init for an adapter that has one). The one list of them: describe sends it as "formats",
     * the daemon refuses any other format at submission, and the worker refuses to load any
     * other extension, so load() only ever sees one of these. */
    const char *const *(*formats)(void);
    /* Optional (NULL: none): the format among `formats` whose files are scripts that get the
     * untrusted-.geo check (adapters/geo_check.h) before they are stored; describe sends it as
     * "script_check" (adapters/PROTOCOL.md, "describe"). */
    const char *(*script_check)(void);
    /* Optional (NULL: the worker's inspect answers "unsupported"): what the mesher sees in a
     * loaded geometry, added to `out` (an empty object): "points", "curves", "surfaces",
     * "volumes" (entity counts), "physical_groups" ([{"dim", "tag", "name"}]) and "bbox"
     * ([xmin, ymin, zmin, xmax, ymax, zmax]). Runs right after every successful load(), in
     * a child forked from the geometry's process as mesh() does (adapters/worker_inspect.c),
     * so it may allocate and change state freely. Returns 0 or a negative code with a
     * message. */
    int (*inspect)(void *handle, json_t *out, char *err, size_t errlen);
    /* Optional (NULL: the adapter cannot mesh one area of a model, and a request with "area"
     * fails): in the evaluation child, before mesh(), keeps only surface `area.surface` (and
     * what bounds it) in the loaded model, with the curves of `area.curves` ([[tag, nodes]])
     * divided into exactly that many nodes, except those of `area.free`, which the area
     * divides by its own size under `params` (the evaluation's, as mesh() gets them;
     * adapters/PROTOCOL.md, "mesh"). Returns 0 or a negative code with a message. */
    int (*restrict_area)(void *handle, const json_t *area, const json_t *params, char *err,
                         size_t errlen);
    /* Optional (NULL: every evaluation runs in a child of its own): whether an evaluation of
     * `params` (resolved, as mesh() gets them) may run in an evaluation child that already
     * meshed other requests for which this also holds, after reuse_reset: only for settings
     * measured to give there, bit for bit, the mesh a fresh child gives (adapters/PROTOCOL.md,
     * "Process model and determinism"). `facts` is what reuse_learn learnt of the geometry so
     * far (0 at first). Runs in the worker; an area request never reuses. */
    int (*reusable)(const json_t *params, unsigned facts);
    /* With `reusable`, optional: what the successful answer of a fresh child to `params`
     * teaches about the geometry; returns the new facts. Runs in the worker. */
    unsigned (*reuse_learn)(const json_t *params, const json_t *answer, unsigned facts);
    /* With `reusable`: in such a child, after an evaluation and before the next, puts the
     * model and the mesher's options back as the load left them (the mesh cleared, every
     * option reset). Returns 0, or -1: the child is not reused. */
    int (*reuse_reset)(void *handle);
};

extern const struct adapter_ops adapter_ops;

#endif
