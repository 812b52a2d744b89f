/* ga/json.c: the GA's whole state to and from JSON, so a job can be checkpointed after any
 * tell and resumed with exactly the candidates it would have asked for next. Reading treats
 * the state as untrusted input (it comes from a file): every field is checked and a bad one
 * is an error message, never an assertion. Doubles are written with 17 significant digits
 * (jansson's default), which reads back bit-identical. */
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "codec.h"
#include "ga_int.h"

#define GA_JSON_FORMAT "meshtune-ga"
#define GA_JSON_VERSION 1

static const char *const type_names[] = {"real", "int", "categorical", "bool"};
static const char *const clone_names[] = {"none", "history", "sibling"};

/* ---- writing ---- */

/* json_object_set_new / json_array_append_new steal the value even on failure, so a NULL
 * from a constructor only needs to be noticed once, at the end: `ok` collects it. */
static void set(json_t *obj, const char *key, json_t *value, int *ok)
{
    if (!value || json_object_set_new(obj, key, value) < 0)
        *ok = 0;
}

static void append(json_t *arr, json_t *value, int *ok)
{
    if (!value || json_array_append_new(arr, value) < 0)
        *ok = 0;
}

static json_t *score_json(double score, int failed)
{
    return failed ? json_null() : json_real(score);
}

static json_t *values_json(const double *values, size_t n, int *ok)
{
    json_t *arr = json_array();
    if (!arr) {
        *ok = 0;
        return NULL;
    }
    for (size_t i = 0; i < n; i++)
        append(arr, json_real(values[i]), ok);
    return arr;
}

static json_t *genes_json(const uint8_t *genes, size_t nbits)
{
    char *s = malloc(nbits + 1);
    json_t *str;
    if (!s)
        return NULL;
    for (size_t i = 0; i < nbits; i++)
        s[i] = genes[i] ? '1' : '0';
    s[nbits] = '\0';
    str = json_string(s);
    free(s);
    return str;
}

static json_t *space_json(const struct ga *ga, int *ok)
{
    json_t *arr = json_array();
    if (!arr) {
        *ok = 0;
        return NULL;
    }
    for (size_t i = 0; i < ga->nvars; i++) {
        const struct ga_var *v = &ga->vars[i];
        json_t *o = json_object();
        if (!o) {
            *ok = 0;
            break;
        }
        set(o, "name", json_string(v->name), ok);
        set(o, "type", json_string(type_names[v->type]), ok);
        if (v->type == GA_REAL || v->type == GA_INT) {
            set(o, "min", json_real(v->min), ok);
            set(o, "max", json_real(v->max), ok);
        } else if (v->type == GA_CATEGORICAL) {
            set(o, "values", json_integer(v->nvalues), ok);
        }
        set(o, "bits", json_integer(v->bits), ok);
        append(arr, o, ok);
    }
    return arr;
}

static json_t *config_json(const struct ga_config *c, int *ok)
{
    json_t *o = json_object();
    if (!o) {
        *ok = 0;
        return NULL;
    }
    set(o, "initial_population", json_integer((json_int_t)c->initial_population), ok);
    set(o, "population", json_integer((json_int_t)c->population), ok);
    set(o, "max_generations", json_integer(c->max_generations), ok);
    set(o, "crossover", json_real(c->crossover), ok);
    set(o, "mutation", json_real(c->mutation), ok);
    set(o, "converge_n", json_integer((json_int_t)c->converge_n), ok);
    set(o, "converge_tol", json_real(c->converge_tol), ok);
    set(o, "max_iterations", json_integer((json_int_t)c->max_iterations), ok);
    set(o, "selection", json_string(c->selection == GA_TOURNAMENT ? "tournament" : "roulette"),
        ok);
    set(o, "tournament_size", json_integer(c->tournament_size), ok);
    set(o, "stratified", json_boolean(c->stratified), ok);
    set(o, "clone_retries", json_integer(c->clone_retries), ok);
    set(o, "guided", json_integer(c->guided), ok);
    set(o, "surrogate", json_string(c->surrogate == GA_SURROGATE_GP ? "gp" : "parzen"), ok);
    set(o, "acquisition",
        json_string(c->acquisition == GA_ACQUISITION_CLIMB ? "climb" : "pool"), ok);
    set(o, "endgame", json_real(c->endgame), ok);
    set(o, "trust_region", json_boolean(c->trust_region), ok);
    set(o, "explore", json_string(c->explore == GA_EXPLORE_BASINS ? "basins" : "uniform"), ok);
    set(o, "sweep", json_string(c->sweep == GA_SWEEP_HOLD ? "hold" : "climb"), ok);
    set(o, "inert", json_boolean(c->inert), ok);
    set(o, "global_box", json_real(c->global_box), ok);
    return o;
}

static json_t *group_json(const struct ga *ga, const struct ga_group *g, int *ok)
{
    json_t *arr = json_array();
    if (!arr) {
        *ok = 0;
        return NULL;
    }
    for (size_t i = 0; i < g->n; i++) {
        json_t *o = json_object();
        if (!o) {
            *ok = 0;
            break;
        }
        set(o, "genes", genes_json(&g->genes[i * ga->nbits], ga->nbits), ok);
        set(o, "values", values_json(&g->values[i * ga->nvars], ga->nvars, ok), ok);
        set(o, "score", score_json(g->score[i], g->failed[i]), ok);
        append(arr, o, ok);
    }
    return arr;
}

/* History entry h: values, score (null when failed), and external, observed, mesh only when
 * they hold. */
static json_t *entry_json(const struct ga *ga, size_t h, int *ok)
{
    json_t *o = json_object();
    if (!o) {
        *ok = 0;
        return NULL;
    }
    set(o, "values", values_json(&ga->hvalues[h * ga->nvars], ga->nvars, ok), ok);
    set(o, "score", score_json(ga->hscore[h], ga->hfailed[h]), ok);
    if (ga->hexternal[h])
        set(o, "external", json_true(), ok);
    if (ga->hprior[h])
        set(o, "observed", json_true(), ok);
    if (ga->hhasmesh[h]) {
        char mesh[65];
        for (size_t i = 0; i < 32; i++)
            snprintf(&mesh[2 * i], 3, "%02x", ga->hmesh[h * 32 + i]);
        set(o, "mesh", json_string(mesh), ok);
    }
    return o;
}

/* The state; with_history 0 leaves the entries out and says how many there are. */
static json_t *state_json(const struct ga *ga, int with_history)
{
    json_t *root = json_object(), *arr;
    char hex[17];
    int ok = root != NULL;

    if (!root)
        return NULL;
    set(root, "format", json_string(GA_JSON_FORMAT), &ok);
    set(root, "version", json_integer(GA_JSON_VERSION), &ok);
    set(root, "space", space_json(ga, &ok), &ok);
    set(root, "config", config_json(&ga->cfg, &ok), &ok);

    /* 64-bit words as hex: JSON integers are signed and many readers take them as doubles. */
    arr = json_array();
    for (int i = 0; arr && i < 4; i++) {
        snprintf(hex, sizeof hex, "%016" PRIx64, ga->rng.s[i]);
        append(arr, json_string(hex), &ok);
    }
    set(root, "rng", arr, &ok);

    set(root, "started", json_boolean(ga->started), &ok);
    set(root, "stop", json_string(ga_stop_name(ga->stop)), &ok);
    set(root, "generation", json_integer(ga->generation), &ok);
    set(root, "meshes", json_integer((json_int_t)ga->meshes), &ok);
    set(root, "external", json_integer((json_int_t)ga->external), &ok);
    set(root, "clones", json_integer((json_int_t)ga->clones), &ok);
    set(root, "observed", json_integer((json_int_t)ga->observed), &ok);

    arr = json_array();
    for (size_t s = 0; arr && s < ga->nseeds; s++)
        append(arr, values_json(&ga->seeds[s * ga->nvars], ga->nvars, &ok), &ok);
    set(root, "seeds", arr, &ok);

    set(root, "parents", group_json(ga, &ga->parents, &ok), &ok);

    arr = json_array();
    for (size_t i = 0; arr && i < ga->gen.n; i++) {
        const struct ga_candidate *c = &ga->cand[i];
        json_t *o = json_object();
        if (!o) {
            ok = 0;
            break;
        }
        set(o, "genes", genes_json(&ga->gen.genes[i * ga->nbits], ga->nbits), &ok);
        set(o, "values", values_json(c->values, ga->nvars, &ok), &ok);
        set(o, "clone", json_string(clone_names[c->clone]), &ok);
        if (c->clone == GA_CLONE_SIBLING)
            set(o, "clone_of", json_integer((json_int_t)c->clone_of), &ok);
        set(o, "seeded", json_boolean(c->seeded), &ok);
        set(o, "told", json_boolean(c->told), &ok);
        if (c->told)
            set(o, "score", score_json(c->score, c->failed), &ok);
        append(arr, o, &ok);
    }
    set(root, "candidates", arr, &ok);

    if (with_history) {
        arr = json_array();
        for (size_t h = 0; arr && h < ga->nhist; h++)
            append(arr, entry_json(ga, h, &ok), &ok);
        set(root, "history", arr, &ok);
    } else {
        set(root, "history_length", json_integer((json_int_t)ga->nhist), &ok);
    }

    if (!ok) {
        json_decref(root);
        return NULL;
    }
    return root;
}

json_t *ga_to_json(const struct ga *ga)
{
    return state_json(ga, 1);
}

json_t *ga_to_json_head(const struct ga *ga)
{
    return state_json(ga, 0);
}

json_t *ga_history_json(const struct ga *ga, size_t h)
{
    int ok = 1;
    json_t *o = h < ga->nhist ? entry_json(ga, h, &ok) : NULL;
    if (!ok) {
        json_decref(o);
        return NULL;
    }
    return o;
}

size_t ga_history_length(const struct ga *ga)
{
    return ga->nhist;
}

const size_t *ga_history_changes(const struct ga *ga, size_t *n)
{
    *n = ga->nchanged;
    return ga->changed;
}

/* ---- reading ---- */

/* Each reader returns 0 or GA_EINVAL with a message naming the field (`what`). */

static int get_size(const json_t *obj, const char *key, size_t max, size_t *out,
                    const char *what, char *err, size_t errlen)
{
    const json_t *v = json_object_get(obj, key);
    if (!json_is_integer(v) || json_integer_value(v) < 0 ||
        (uint64_t)json_integer_value(v) > max)
        return ga_error(err, errlen, GA_EINVAL, "%s: \"%s\" must be an integer 0 .. %zu",
                        what, key, max);
    *out = (size_t)json_integer_value(v);
    return 0;
}

static int get_double(const json_t *obj, const char *key, double *out, const char *what,
                      char *err, size_t errlen)
{
    const json_t *v = json_object_get(obj, key);
    if (!json_is_number(v) || !isfinite(json_number_value(v)))
        return ga_error(err, errlen, GA_EINVAL, "%s: \"%s\" must be a number", what, key);
    *out = json_number_value(v);
    return 0;
}

static int get_bool(const json_t *obj, const char *key, int *out, const char *what,
                    char *err, size_t errlen)
{
    const json_t *v = json_object_get(obj, key);
    if (!json_is_boolean(v))
        return ga_error(err, errlen, GA_EINVAL, "%s: \"%s\" must be true or false", what, key);
    *out = json_is_true(v);
    return 0;
}

/* Score: a finite number, or null for a failed evaluation. */
static int get_score(const json_t *obj, double *score, int *failed, const char *what,
                     char *err, size_t errlen)
{
    const json_t *v = json_object_get(obj, "score");
    if (json_is_null(v)) {
        *score = 0;
        *failed = 1;
        return 0;
    }
    *failed = 0;
    return get_double(obj, "score", score, what, err, errlen);
}

static int get_values(const struct ga *ga, const json_t *arr, double *out, const char *what,
                      char *err, size_t errlen)
{
    if (!json_is_array(arr) || json_array_size(arr) != ga->nvars)
        return ga_error(err, errlen, GA_EINVAL, "%s: \"values\" must be an array of %zu numbers",
                        what, ga->nvars);
    for (size_t k = 0; k < ga->nvars; k++) {
        const json_t *v = json_array_get(arr, k);
        uint32_t gene;
        if (!json_is_number(v) || ga_codec_encode(&ga->vars[k], json_number_value(v), &gene) < 0)
            return ga_error(err, errlen, GA_EINVAL, "%s: value %zu is not in the domain of "
                            "\"%s\"", what, k, ga->vars[k].name);
        out[k] = json_number_value(v);
    }
    return 0;
}

static int get_genes(const struct ga *ga, const json_t *obj, uint8_t *out, const char *what,
                     char *err, size_t errlen)
{
    const char *s = json_string_value(json_object_get(obj, "genes"));
    if (!s || strlen(s) != ga->nbits || strspn(s, "01") != ga->nbits)
        return ga_error(err, errlen, GA_EINVAL, "%s: \"genes\" must be %zu characters 0 or 1",
                        what, ga->nbits);
    for (size_t i = 0; i < ga->nbits; i++)
        out[i] = s[i] == '1';
    return 0;
}

static int read_space(const json_t *arr, struct ga_var **vars, size_t *nvars, char *err,
                      size_t errlen)
{
    char what[64];
    size_t n = json_array_size(arr);
    if (!json_is_array(arr) || n == 0 || n > 100000)
        return ga_error(err, errlen, GA_EINVAL, "\"space\" must be a non-empty array");
    *vars = calloc(n, sizeof **vars);
    if (!*vars)
        return ga_error(err, errlen, GA_ENOMEM, "out of memory");
    *nvars = n;
    for (size_t i = 0; i < n; i++) {
        const json_t *o = json_array_get(arr, i);
        struct ga_var *v = &(*vars)[i];
        const char *type = json_string_value(json_object_get(o, "type"));
        size_t bits, nvalues;
        int t;

        snprintf(what, sizeof what, "space[%zu]", i);
        v->name = json_string_value(json_object_get(o, "name")); /* borrowed from arr */
        if (!v->name)
            return ga_error(err, errlen, GA_EINVAL, "%s: \"name\" must be a string", what);
        for (t = 0; t < 4; t++)
            if (type && strcmp(type, type_names[t]) == 0)
                break;
        if (t == 4)
            return ga_error(err, errlen, GA_EINVAL, "%s: unknown \"type\"", what);
        v->type = (enum ga_var_type)t;
        if (get_size(o, "bits", GA_BITS_MAX, &bits, what, err, errlen) < 0)
            return GA_EINVAL;
        v->bits = (unsigned)bits;
        if (v->type == GA_REAL || v->type == GA_INT) {
            if (get_double(o, "min", &v->min, what, err, errlen) < 0 ||
                get_double(o, "max", &v->max, what, err, errlen) < 0)
                return GA_EINVAL;
        } else if (v->type == GA_CATEGORICAL) {
            if (get_size(o, "values", (size_t)1 << GA_BITS_MAX, &nvalues, what, err, errlen) < 0)
                return GA_EINVAL;
            v->nvalues = (unsigned)nvalues;
        }
    }
    return 0;
}

/* A setting that later versions added: 0 when absent or `old` (what states written before
 * it ran), 1 when `new`, else GA_EINVAL naming it. */
static int get_setting(const json_t *o, const char *key, const char *old, const char *new,
                       char *err, size_t errlen)
{
    const json_t *v = json_object_get(o, key);
    const char *s = json_string_value(v);
    if (!v || (s && strcmp(s, old) == 0))
        return 0;
    if (s && strcmp(s, new) == 0)
        return 1;
    return ga_error(err, errlen, GA_EINVAL, "config: unknown \"%s\"", key);
}

static int read_config(const json_t *o, struct ga_config *c, char *err, size_t errlen)
{
    const char *what = "config", *sel;
    int k;
    size_t gens, tsize, retries;
    if (!json_is_object(o))
        return ga_error(err, errlen, GA_EINVAL, "\"config\" must be an object");
    if (get_size(o, "initial_population", SIZE_MAX, &c->initial_population, what, err,
                 errlen) < 0 ||
        get_size(o, "population", SIZE_MAX, &c->population, what, err, errlen) < 0 ||
        get_size(o, "max_generations", UINT32_MAX, &gens, what, err, errlen) < 0 ||
        get_double(o, "crossover", &c->crossover, what, err, errlen) < 0 ||
        get_double(o, "mutation", &c->mutation, what, err, errlen) < 0 ||
        get_size(o, "converge_n", SIZE_MAX, &c->converge_n, what, err, errlen) < 0 ||
        get_double(o, "converge_tol", &c->converge_tol, what, err, errlen) < 0 ||
        get_size(o, "max_iterations", SIZE_MAX, &c->max_iterations, what, err, errlen) < 0 ||
        get_size(o, "tournament_size", UINT32_MAX, &tsize, what, err, errlen) < 0 ||
        get_bool(o, "stratified", &c->stratified, what, err, errlen) < 0 ||
        get_size(o, "clone_retries", UINT32_MAX, &retries, what, err, errlen) < 0)
        return GA_EINVAL;
    c->max_generations = (unsigned)gens;
    c->tournament_size = (unsigned)tsize;
    c->clone_retries = (unsigned)retries;
    /* States written before guided breeding existed have no "guided": the paper's breeding. */
    c->guided = 0;
    if (json_object_get(o, "guided")) {
        size_t guided;
        if (get_size(o, "guided", 10000, &guided, what, err, errlen) < 0)
            return GA_EINVAL;
        c->guided = (unsigned)guided;
    }
    /* States written before the Gaussian process existed have no "surrogate": Parzen's;
     * before the acquisition was climbed no "acquisition": the pool's. */
    if ((k = get_setting(o, "surrogate", "parzen", "gp", err, errlen)) < 0)
        return k;
    c->surrogate = k ? GA_SURROGATE_GP : GA_SURROGATE_PARZEN;
    if ((k = get_setting(o, "acquisition", "pool", "climb", err, errlen)) < 0)
        return k;
    c->acquisition = k ? GA_ACQUISITION_CLIMB : GA_ACQUISITION_POOL;
    /* States written before the endgame, the trust region and the basins' explore pick
     * existed: all three off. */
    if ((k = get_setting(o, "explore", "uniform", "basins", err, errlen)) < 0)
        return k;
    c->explore = k ? GA_EXPLORE_BASINS : GA_EXPLORE_UNIFORM;
    c->endgame = 0;
    c->trust_region = 0;
    if (json_object_get(o, "endgame") &&
        get_double(o, "endgame", &c->endgame, what, err, errlen) < 0)
        return GA_EINVAL;
    if (json_object_get(o, "trust_region") &&
        get_bool(o, "trust_region", &c->trust_region, what, err, errlen) < 0)
        return GA_EINVAL;
    /* States written before the held sweep and the inert-clone prediction: the climbed
     * sweep, no prediction, as those runs bred. */
    if ((k = get_setting(o, "sweep", "climb", "hold", err, errlen)) < 0)
        return k;
    c->sweep = k ? GA_SWEEP_HOLD : GA_SWEEP_CLIMB;
    c->inert = 0;
    if (json_object_get(o, "inert") && get_bool(o, "inert", &c->inert, what, err, errlen) < 0)
        return GA_EINVAL;
    /* and before the global picks' box: none */
    c->global_box = 0;
    if (json_object_get(o, "global_box") &&
        get_double(o, "global_box", &c->global_box, what, err, errlen) < 0)
        return GA_EINVAL;
    sel = json_string_value(json_object_get(o, "selection"));
    if (sel && strcmp(sel, "roulette") == 0)
        c->selection = GA_ROULETTE;
    else if (sel && strcmp(sel, "tournament") == 0)
        c->selection = GA_TOURNAMENT;
    else
        return ga_error(err, errlen, GA_EINVAL, "config: unknown \"selection\"");
    return 0;
}

static int read_group(struct ga *ga, const json_t *arr, struct ga_group *g, const char *key,
                      char *err, size_t errlen)
{
    char what[64];
    if (!json_is_array(arr) || json_array_size(arr) > g->cap)
        return ga_error(err, errlen, GA_EINVAL, "\"%s\" must be an array of at most %zu",
                        key, g->cap);
    g->n = json_array_size(arr);
    for (size_t i = 0; i < g->n; i++) {
        const json_t *o = json_array_get(arr, i);
        snprintf(what, sizeof what, "%s[%zu]", key, i);
        if (get_genes(ga, o, &g->genes[i * ga->nbits], what, err, errlen) < 0 ||
            get_values(ga, json_object_get(o, "values"), &g->values[i * ga->nvars], what, err,
                       errlen) < 0 ||
            get_score(o, &g->score[i], &g->failed[i], what, err, errlen) < 0)
            return GA_EINVAL;
    }
    return 0;
}

static int read_candidates(struct ga *ga, const json_t *arr, char *err, size_t errlen)
{
    char what[64];
    /* Unlike parents, candidates carry a score only once told. */
    if (!json_is_array(arr) || json_array_size(arr) > ga->gen.cap)
        return ga_error(err, errlen, GA_EINVAL, "\"candidates\" must be an array of at most "
                        "%zu", ga->gen.cap);
    ga->gen.n = json_array_size(arr);
    for (size_t i = 0; i < ga->gen.n; i++) {
        const json_t *o = json_array_get(arr, i);
        struct ga_candidate *c = &ga->cand[i];
        const char *clone = json_string_value(json_object_get(o, "clone"));
        int k;

        snprintf(what, sizeof what, "candidates[%zu]", i);
        memset(c, 0, sizeof *c);
        if (get_genes(ga, o, &ga->gen.genes[i * ga->nbits], what, err, errlen) < 0 ||
            get_values(ga, json_object_get(o, "values"), &ga->gen.values[i * ga->nvars], what,
                       err, errlen) < 0 ||
            get_bool(o, "seeded", &c->seeded, what, err, errlen) < 0 ||
            get_bool(o, "told", &c->told, what, err, errlen) < 0)
            return GA_EINVAL;
        for (k = 0; k < 3; k++)
            if (clone && strcmp(clone, clone_names[k]) == 0)
                break;
        if (k == 3)
            return ga_error(err, errlen, GA_EINVAL, "%s: unknown \"clone\"", what);
        c->clone = (enum ga_clone)k;
        if (c->clone == GA_CLONE_SIBLING) {
            if (get_size(o, "clone_of", i ? i - 1 : 0, &c->clone_of, what, err, errlen) < 0)
                return GA_EINVAL;
            if (i == 0 || ga->cand[c->clone_of].clone != GA_CLONE_NONE)
                return ga_error(err, errlen, GA_EINVAL, "%s: \"clone_of\" must name an "
                                "earlier candidate that is not a clone", what);
        }
        if (c->clone == GA_CLONE_SIBLING && c->told != ga->cand[c->clone_of].told)
            return ga_error(err, errlen, GA_EINVAL, "%s: a sibling clone is told exactly when "
                            "its original is", what);
        if (c->told && get_score(o, &c->score, &c->failed, what, err, errlen) < 0)
            return GA_EINVAL;
        if (c->clone == GA_CLONE_HISTORY && !c->told)
            return ga_error(err, errlen, GA_EINVAL, "%s: a history clone must be told", what);
        c->values = &ga->gen.values[i * ga->nvars];
        /* A candidate to evaluate is in the history exactly when it was told: otherwise a
         * later tell would add a duplicate, or a told score would be missing. */
        if (c->clone == GA_CLONE_NONE &&
            (ga_history_find(ga, c->values) != SIZE_MAX) != (c->told != 0))
            return ga_error(err, errlen, GA_EINVAL, "%s: \"told\" disagrees with the history",
                            what);
    }
    return 0;
}

static int hex_digest(const char *hex, uint8_t *out)
{
    if (!hex || strlen(hex) != 64 || strspn(hex, "0123456789abcdef") != 64)
        return -1;
    for (size_t i = 0; i < 32; i++) {
        unsigned byte;
        if (sscanf(&hex[2 * i], "%2x", &byte) != 1)
            return -1;
        out[i] = (uint8_t)byte;
    }
    return 0;
}

static int read_history(struct ga *ga, const json_t *arr, char *err, size_t errlen)
{
    char what[64];
    double *values;
    int rc = 0;

    if (!json_is_array(arr))
        return ga_error(err, errlen, GA_EINVAL, "\"history\" must be an array");
    values = malloc(ga->nvars * sizeof *values);
    if (!values)
        return ga_error(err, errlen, GA_ENOMEM, "out of memory");
    for (size_t h = 0; h < json_array_size(arr); h++) {
        const json_t *o = json_array_get(arr, h);
        const json_t *ext = json_object_get(o, "external");
        const json_t *obs = json_object_get(o, "observed");
        const json_t *mesh = json_object_get(o, "mesh");
        uint8_t digest[32];
        double score;
        int failed;

        snprintf(what, sizeof what, "history[%zu]", h);
        if (get_values(ga, json_object_get(o, "values"), values, what, err, errlen) < 0 ||
            get_score(o, &score, &failed, what, err, errlen) < 0) {
            rc = GA_EINVAL;
            goto out;
        }
        if (ext && !json_is_boolean(ext)) {
            rc = ga_error(err, errlen, GA_EINVAL, "%s: \"external\" must be true or false",
                          what);
            goto out;
        }
        if (obs && !json_is_boolean(obs)) {
            rc = ga_error(err, errlen, GA_EINVAL, "%s: \"observed\" must be true or false",
                          what);
            goto out;
        }
        if (mesh && (failed || hex_digest(json_string_value(mesh), digest) < 0)) {
            rc = ga_error(err, errlen, GA_EINVAL, "%s: \"mesh\" must be 64 lowercase hex "
                          "digits, on a successful evaluation only", what);
            goto out;
        }
        if (ga_history_find(ga, values) != SIZE_MAX) {
            rc = ga_error(err, errlen, GA_EINVAL, "%s: the same values appear earlier", what);
            goto out;
        }
        rc = ga_history_add(ga, values, score, failed, json_is_true(ext), json_is_true(obs),
                            mesh ? digest : NULL);
        if (rc < 0) {
            ga_error(err, errlen, rc, "out of memory");
            goto out;
        }
    }
out:
    free(values);
    return rc;
}

/* The entries to read: the state's own "history", or, for a state written by
 * ga_to_json_head, `history`, which must hold exactly "history_length" entries. */
static const json_t *history_of(const json_t *state, const json_t *history, char *err,
                                size_t errlen)
{
    const json_t *own = json_object_get(state, "history");
    const json_t *len = json_object_get(state, "history_length");
    size_t given = json_array_size(history);
    if (history && !json_is_array(history)) {
        ga_error(err, errlen, GA_EINVAL, "the history given apart must be an array");
        return NULL;
    }
    if (!len) {
        if (!json_is_array(own))
            ga_error(err, errlen, GA_EINVAL, "\"history\" must be an array");
        else if (given > 0)
            ga_error(err, errlen, GA_EINVAL, "a state with its \"history\" inline takes no "
                     "entries apart (%zu given)", given);
        else
            return own;
        return NULL;
    }
    if (own) {
        ga_error(err, errlen, GA_EINVAL, "a state has \"history\" or \"history_length\", "
                 "not both");
        return NULL;
    }
    if (!json_is_integer(len) || json_integer_value(len) < 0 ||
        (uint64_t)json_integer_value(len) != given) {
        ga_error(err, errlen, GA_EINVAL, "the state's history has %" JSON_INTEGER_FORMAT
                 " entries, %zu were given", json_is_integer(len) ? json_integer_value(len) : -1,
                 given);
        return NULL;
    }
    return history;
}

struct ga *ga_from_json(const json_t *state, char *err, size_t errlen)
{
    return ga_from_json_history(state, NULL, err, errlen);
}

struct ga *ga_from_json_history(const json_t *state, const json_t *history, char *err,
                                size_t errlen)
{
    struct ga_var *vars = NULL;
    struct ga_space space;
    struct ga_config cfg;
    struct ga *ga = NULL;
    const json_t *v, *seeds, *entries;
    const char *s;
    size_t nvars = 0, n;
    int started = 0, k;

    if (!json_is_object(state) ||
        !(s = json_string_value(json_object_get(state, "format"))) ||
        strcmp(s, GA_JSON_FORMAT) != 0) {
        ga_error(err, errlen, GA_EINVAL, "not a GA state (\"format\" is not \"%s\")",
                 GA_JSON_FORMAT);
        goto fail;
    }
    v = json_object_get(state, "version");
    if (!json_is_integer(v) || json_integer_value(v) != GA_JSON_VERSION) {
        ga_error(err, errlen, GA_EINVAL, "GA state version is not %d", GA_JSON_VERSION);
        goto fail;
    }
    if (read_space(json_object_get(state, "space"), &vars, &nvars, err, errlen) < 0 ||
        read_config(json_object_get(state, "config"), &cfg, err, errlen) < 0)
        goto fail;
    space.vars = vars;
    space.nvars = nvars;
    ga = ga_alloc(&space, &cfg, err, errlen);
    if (!ga)
        goto fail;

    v = json_object_get(state, "rng");
    if (!json_is_array(v) || json_array_size(v) != 4) {
        ga_error(err, errlen, GA_EINVAL, "\"rng\" must be 4 hex strings");
        goto fail;
    }
    for (size_t i = 0; i < 4; i++) {
        const char *hex = json_string_value(json_array_get(v, i));
        char *end;
        if (!hex || strlen(hex) != 16 || strspn(hex, "0123456789abcdef") != 16) {
            ga_error(err, errlen, GA_EINVAL, "\"rng\" must be 4 hex strings");
            goto fail;
        }
        ga->rng.s[i] = (uint64_t)strtoull(hex, &end, 16);
    }
    if ((ga->rng.s[0] | ga->rng.s[1] | ga->rng.s[2] | ga->rng.s[3]) == 0) {
        ga_error(err, errlen, GA_EINVAL, "\"rng\" state is all zero");
        goto fail;
    }

    if (get_bool(state, "started", &started, "state", err, errlen) < 0 ||
        get_size(state, "generation", UINT32_MAX, &n, "state", err, errlen) < 0)
        goto fail;
    ga->started = started;
    ga->generation = (unsigned)n;
    s = json_string_value(json_object_get(state, "stop"));
    for (k = 0; k <= GA_MAX_ITERATIONS; k++)
        if (s && strcmp(s, ga_stop_name((enum ga_stop)k)) == 0)
            break;
    if (k > GA_MAX_ITERATIONS) {
        ga_error(err, errlen, GA_EINVAL, "unknown \"stop\"");
        goto fail;
    }
    ga->stop = (enum ga_stop)k;
    if (get_size(state, "clones", SIZE_MAX, &ga->clones, "state", err, errlen) < 0 ||
        get_size(state, "meshes", SIZE_MAX, &ga->meshes, "state", err, errlen) < 0 ||
        get_size(state, "external", SIZE_MAX, &ga->external, "state", err, errlen) < 0)
        goto fail;
    if (json_object_get(state, "observed") &&
        get_size(state, "observed", SIZE_MAX, &ga->observed, "state", err, errlen) < 0)
        goto fail;

    seeds = json_object_get(state, "seeds");
    if (!json_is_array(seeds) || json_array_size(seeds) > cfg.initial_population ||
        (started && json_array_size(seeds) > 0)) {
        ga_error(err, errlen, GA_EINVAL, "\"seeds\" must be an array of at most %zu designs, "
                 "empty once started", cfg.initial_population);
        goto fail;
    }
    for (size_t i = 0; i < json_array_size(seeds); i++) {
        if (get_values(ga, json_array_get(seeds, i), &ga->seeds[i * ga->nvars], "seeds", err,
                       errlen) < 0)
            goto fail;
        ga->nseeds++;
    }

    if (!(entries = history_of(state, history, err, errlen)) ||
        read_history(ga, entries, err, errlen) < 0 ||
        read_group(ga, json_object_get(state, "parents"), &ga->parents, "parents", err,
                   errlen) < 0 ||
        read_candidates(ga, json_object_get(state, "candidates"), err, errlen) < 0)
        goto fail;
    ga_link_candidates(ga);
    if (started && ga->stop == GA_RUNNING && (ga->gen.n == 0 || ga->untold == 0)) {
        ga_error(err, errlen, GA_EINVAL, "a running GA state must have candidates still to "
                 "be told");
        goto fail;
    }
    if (!started && (ga->gen.n || ga->parents.n || ga->nhist != ga->priors ||
                     ga->stop != GA_RUNNING)) {
        ga_error(err, errlen, GA_EINVAL, "a GA state that has not started has no "
                 "generation, parents or history but observations");
        goto fail;
    }
    free(vars);
    return ga;

fail:
    ga_free(ga);
    free(vars);
    return NULL;
}
