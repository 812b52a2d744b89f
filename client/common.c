/* common.c: the pieces every daemon command of `meshtune` shares (client/client.h): common
 * options, connecting and calling with the right exit status, argument parsers, geometry
 * files, number and progress formatting. No output policy lives here beyond messages. */
#include "client.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include <unistd.h>

#include "../adapters/geo_bundle.h"
#include "../adapters/geo_check.h"
#include "../util/base64.h"
#include "../util/file.h"
#include "../util/utf8.h"

const char *client_opt_value(const char *cmd, int argc, char **argv, int *i)
{
    const char *eq = strchr(argv[*i], '=');
    if (eq && argv[*i][0] == '-' && argv[*i][1] == '-')
        return eq + 1;
    if (*i + 1 >= argc) {
        fprintf(stderr, "meshtune %s: %s needs a value\n", cmd, argv[*i]);
        return NULL;
    }
    return argv[++*i];
}

int client_opt_is(const char *arg, const char *name)
{
    size_t n = strlen(name);
    return !strncmp(arg, name, n) && (arg[n] == '\0' || arg[n] == '=');
}

int client_common_opt(const char *cmd, int argc, char **argv, int *i, struct client_opts *o)
{
    if (!strcmp(argv[*i], "--json")) {
        o->json = 1;
        return 1;
    }
    return client_connection_opt(cmd, argc, argv, i, o);
}

int client_connection_opt(const char *cmd, int argc, char **argv, int *i,
                          struct client_opts *o)
{
    const char *a = argv[*i];
    if (client_opt_is(a, "--connect")) {
        return (o->connect = client_opt_value(cmd, argc, argv, i)) ? 1 : -1;
    }
    if (client_opt_is(a, "--token-file")) {
        return (o->token_file = client_opt_value(cmd, argc, argv, i)) ? 1 : -1;
    }
    return 0;
}

int client_connect(const char *cmd, const struct client_opts *o, struct rpc_client *c)
{
    struct rpc_error e = {0};
    int rc = rpc_client_connect(c, o->connect, o->token_file, &e);
    if (rc == 0)
        return EXIT_OK;
    if (rc == RPC_CLIENT_EDAEMON) {
        fprintf(stderr, "meshtune %s: %s (%d)\n", cmd, e.message, e.code);
        return EXIT_DAEMON;
    }
    fprintf(stderr, "meshtune %s: %s\n", cmd, e.message);
    return !strncmp(e.message, "token file", 10) ? EXIT_FILE : EXIT_UNREACHABLE;
}

int client_call(const char *cmd, struct rpc_client *c, const char *method, json_t *params,
                json_t **result)
{
    struct rpc_error e = {0};
    int rc = rpc_client_call(c, method, params, result, &e);
    if (rc == 0)
        return EXIT_OK;
    if (rc == RPC_CLIENT_EDAEMON) {
        fprintf(stderr, "meshtune %s: %s (%s, %d)\n", cmd, e.message, rpc_code_name(e.code),
                e.code);
        return EXIT_DAEMON;
    }
    fprintf(stderr, "meshtune %s: %s\n", cmd, e.message);
    return EXIT_UNREACHABLE;
}

int client_connect_call(const char *cmd, const struct client_opts *o, const char *method,
                        json_t *params, json_t **result)
{
    struct rpc_client c;
    int rc = client_connect(cmd, o, &c);
    if (rc != EXIT_OK) {
        json_decref(params);
        return rc;
    }
    rc = client_call(cmd, &c, method, params, result);
    rpc_client_close(&c);
    return rc;
}

int client_wants_help(int argc, char **argv)
{
    for (int i = 1; i < argc; i++)
        if (!strcmp(argv[i], "-h") || !strcmp(argv[i], "--help"))
            return 1;
    return 0;
}

int client_parse_job_args(const char *cmd, int argc, char **argv, struct client_opts *o,
                          long long *job, int job_required, const char *usage)
{
    if (job)
        *job = 0;
    for (int i = 1; i < argc; i++) {
        int k = client_common_opt(cmd, argc, argv, &i, o);
        if (k < 0)
            return -1;
        if (k)
            continue;
        if (!job || argv[i][0] == '-' || *job) {
            fprintf(stderr, "meshtune %s: unexpected '%s'\nusage: %s\n", cmd, argv[i], usage);
            return -1;
        }
        if (client_parse_job(cmd, argv[i], job) < 0)
            return -1;
    }
    if (job && job_required && !*job) {
        fprintf(stderr, "usage: %s\n", usage);
        return -1;
    }
    return 0;
}

int client_write_output(const char *cmd, const char *path,
                        int (*draw)(FILE *f, void *data, char *err, size_t errlen), void *data)
{
    char err[512] = "";
    int to_file = path && strcmp(path, "-") != 0;
    FILE *f = to_file ? fopen(path, "w") : stdout;
    int rc;
    if (!f) {
        fprintf(stderr, "meshtune %s: %s: %s\n", cmd, path, strerror(errno));
        return EXIT_FILE;
    }
    rc = draw(f, data, err, sizeof err);
    if (to_file && fclose(f) != 0 && rc == 0) {
        rc = -errno;
        snprintf(err, sizeof err, "%s", strerror(errno));
    }
    if (rc != 0) {
        fprintf(stderr, "meshtune %s: %s%s%s\n", cmd, to_file ? path : "", to_file ? ": " : "",
                err[0] ? err : strerror(-rc));
        return rc == -EINVAL ? EXIT_USAGE : EXIT_FILE;
    }
    if (to_file)
        fprintf(stderr, "meshtune %s: wrote %s\n", cmd, path);
    return EXIT_OK;
}

void client_print_json(const json_t *j)
{
    char *s = json_dumps(j, JSON_COMPACT | JSON_ENCODE_ANY);
    if (s) {
        puts(s);
        free(s);
    }
}

int client_parse_number(const char *cmd, const char *opt, const char *s, double *out)
{
    char *end;
    errno = 0;
    *out = strtod(s, &end);
    if (errno || end == s || *end || !isfinite(*out)) {
        fprintf(stderr, "meshtune %s: %s: expected a number, got '%s'\n", cmd, opt, s);
        return -1;
    }
    return 0;
}

int client_parse_int(const char *cmd, const char *opt, const char *s, long long min,
                     long long max, long long *out)
{
    char *end;
    errno = 0;
    *out = strtoll(s, &end, 10);
    if (errno || end == s || *end || *out < min || *out > max) {
        fprintf(stderr, "meshtune %s: %s: expected an integer %lld..%lld, got '%s'\n", cmd, opt,
                min, max, s);
        return -1;
    }
    return 0;
}

int client_parse_job(const char *cmd, const char *s, long long *job)
{
    return client_parse_int(cmd, "JOB", s, 1, (long long)1 << 53, job);
}

json_t *client_number_json(double x)
{
    if (x == floor(x) && fabs(x) < 9e15)
        return json_integer((json_int_t)x);
    return json_real(x);
}

/* "0.67S" → 0.67 with *relative set; "2" → 2. The suffix S means "times the job's target
 * size" (metric.size), the protocol's relative form of a length. */
static int parse_length(const char *cmd, const char *opt, const char *s, double *x,
                        int *relative)
{
    size_t n = strlen(s);
    char num[64];
    *relative = n > 1 && s[n - 1] == 'S';
    if (!*relative)
        return client_parse_number(cmd, opt, s, x);
    if (n - 1 >= sizeof num) {
        fprintf(stderr, "meshtune %s: %s: expected a number, got '%s'\n", cmd, opt, s);
        return -1;
    }
    snprintf(num, sizeof num, "%.*s", (int)(n - 1), s);
    if (client_parse_number(cmd, opt, num, x) < 0)
        return -1;
    if (!(*x > 0)) {
        fprintf(stderr, "meshtune %s: %s: a fraction of the size S must be positive, got '%s'\n",
                cmd, opt, s);
        return -1;
    }
    return 0;
}

static const char var_forms[] =
    "NAME, NAME=MIN:MAX[:BITS], NAME=MINS:MAXS[:BITS] (fractions of the size S) or "
    "NAME=V1,V2,...";

/* MIN:MAX[:BITS] (each end a length or a fraction of S, both the same) into v. */
static int parse_range(const char *cmd, const char *arg, char *range, json_t *v)
{
    char *tok, *save = NULL, opt[300];
    double x[3];
    int rel[3] = {0, 0, 0}, k = 0;

    snprintf(opt, sizeof opt, "--var %s", arg);
    for (tok = strtok_r(range, ":", &save); tok; tok = strtok_r(NULL, ":", &save)) {
        if (k == 3) {
            fprintf(stderr, "meshtune %s: %s: expected %s\n", cmd, opt, var_forms);
            return -1;
        }
        if (k < 2 ? parse_length(cmd, opt, tok, &x[k], &rel[k]) < 0
                  : client_parse_number(cmd, opt, tok, &x[k]) < 0)
            return -1;
        k++;
    }
    if (k < 2) {
        fprintf(stderr, "meshtune %s: --var %s: expected %s\n", cmd, arg, var_forms);
        return -1;
    }
    if (rel[0] != rel[1]) {
        fprintf(stderr, "meshtune %s: --var %s: one end is a fraction of the size S and the "
                "other a length; write both ends with S (0.67S:1.5S) or neither\n", cmd, arg);
        return -1;
    }
    if (rel[0])
        json_object_set_new(v, "relative", json_true());
    json_object_set_new(v, "min", client_number_json(x[0]));
    json_object_set_new(v, "max", client_number_json(x[1]));
    if (k == 3) {
        if (x[2] != floor(x[2]) || x[2] < 1 || x[2] > 30) {
            fprintf(stderr, "meshtune %s: --var %s: BITS must be an integer 1..30\n", cmd, arg);
            return -1;
        }
        json_object_set_new(v, "bits", json_integer((json_int_t)x[2]));
    }
    return 0;
}

int client_parse_var(const char *cmd, const char *arg, json_t **out)
{
    const char *eq = strchr(arg, '=');
    char name[256], *copy, *tok, *save = NULL;
    json_t *v;
    size_t n = eq ? (size_t)(eq - arg) : strlen(arg);

    if (n == 0 || n >= sizeof name || (eq && !eq[1])) {
        fprintf(stderr, "meshtune %s: --var: expected %s, got '%s'\n", cmd, var_forms, arg);
        return -1;
    }
    memcpy(name, arg, n);
    name[n] = '\0';
    v = json_pack("{s:s}", "name", name);
    if (!eq) {
        *out = v;
        return 0;
    }
    copy = strdup(eq + 1);
    if (strchr(copy, ':')) {
        if (parse_range(cmd, arg, copy, v) < 0)
            goto fail;
    } else {
        json_t *values = json_array();
        for (tok = strtok_r(copy, ",", &save); tok; tok = strtok_r(NULL, ",", &save)) {
            double x;
            char opt[300];
            snprintf(opt, sizeof opt, "--var %s", arg);
            if (client_parse_number(cmd, opt, tok, &x) < 0) {
                json_decref(values);
                goto fail;
            }
            json_array_append_new(values, client_number_json(x));
        }
        json_object_set_new(v, "values", values);
    }
    free(copy);
    *out = v;
    return 0;
fail:
    free(copy);
    json_decref(v);
    return -1;
}

int client_parse_set(const char *cmd, const char *arg, json_t *fixed)
{
    const char *eq = strchr(arg, '=');
    char name[256], opt[270];
    double x;
    int relative;
    json_t *v;

    if (!eq || eq == arg || (size_t)(eq - arg) >= sizeof name || !eq[1]) {
        fprintf(stderr, "meshtune %s: --set: expected NAME=VALUE, got '%s'\n", cmd, arg);
        return -1;
    }
    snprintf(name, sizeof name, "%.*s", (int)(eq - arg), arg);
    snprintf(opt, sizeof opt, "--set %s", name);
    if (!strcmp(eq + 1, "true") || !strcmp(eq + 1, "false"))
        v = json_boolean(eq[1] == 't');
    else if (parse_length(cmd, opt, eq + 1, &x, &relative) < 0)
        return -1;
    else if (relative)
        v = json_pack("{s:o}", "relative", client_number_json(x));
    else
        v = client_number_json(x);
    json_object_set_new(fixed, name, v);
    return 0;
}

/* Valid UTF-8 (jansson's rules) without NUL bytes travels as a JSON string; anything else as
 * base64. */
static int is_text(const unsigned char *p, size_t n)
{
    size_t i = 0, k;
    for (; i < n; i += k)
        if (p[i] == 0 || (k = utf8_sequence_len(p + i, n - i)) == 0)
            return 0;
    return 1;
}

json_t *client_geometry_from_file(const char *cmd, const char *path, const char *format)
{
    char *buf, ext[17];
    size_t n;
    json_t *g = NULL;
    int rc;

    if (!format) {
        /* The file's extension, as the daemon reads it: which formats an adapter takes is
         * its description's (`meshtune adapters`), not a list here. */
        const char *slash = strrchr(path, '/'), *dot = strrchr(path, '.');
        size_t k = 0;
        if (dot && (!slash || dot > slash))
            for (dot++; k < sizeof ext - 1 && isalnum((unsigned char)dot[k]); k++)
                ext[k] = (char)tolower((unsigned char)dot[k]);
        ext[k] = '\0';
        if (k == 0 || (dot && dot[k])) {
            fprintf(stderr, "meshtune %s: %s: the file name says no format; give --format (the "
                    "adapter's formats: meshtune adapters)\n", cmd, path);
            return NULL;
        }
        format = ext;
    }
    if ((rc = file_read(path, 0, &buf, &n)) < 0) {
        fprintf(stderr, "meshtune %s: %s: %s\n", cmd, path, strerror(-rc));
        return NULL;
    }
    if (is_text((const unsigned char *)buf, n)) /* jansson may still refuse it (overlong forms) */
        g = json_pack("{s:s, s:s%}", "format", format, "content", buf, n);
    if (!g) {
        char *b64 = base64_encode(buf, n, NULL);
        if (b64)
            g = json_pack("{s:s, s:s}", "format", format, "content_base64", b64);
        free(b64);
    }
    if (!g)
        fprintf(stderr, "meshtune %s: %s: out of memory\n", cmd, path);
    free(buf);
    return g;
}

/* ---- a bundle from a folder ---- */

struct bundle_scan {
    const char *cmd, *dir, *from; /* `from`: the file being scanned, for messages */
    json_t *files;                /* the bundle's files so far (borrowed) */
    const char *main_name;
    int failed;
};

static int bundle_has(const struct bundle_scan *b, const char *name)
{
    size_t i;
    json_t *f;
    if (!strcmp(name, b->main_name))
        return 1;
    json_array_foreach(b->files, i, f)
        if (!strcmp(json_string_value(json_object_get(f, "name")), name))
            return 1;
    return 0;
}

/* A name a script reads: the folder's file of that name joins the bundle (once). Names that
 * are not plain are left out: the daemon refuses them, naming the line. */
static void bundle_ref(const char *name, size_t len, int reads, void *data)
{
    struct bundle_scan *b = data;
    char n[GEO_BUNDLE_NAME_MAX + 1], path[4096];
    json_t *g;
    (void)reads;
    if (b->failed || len > GEO_BUNDLE_NAME_MAX)
        return;
    memcpy(n, name, len);
    n[len] = '\0';
    if (geo_bundle_name_refusal(n) || bundle_has(b, n))
        return;
    snprintf(path, sizeof path, "%s/%s", b->dir, n);
    if (access(path, R_OK) != 0) {
        fprintf(stderr, "meshtune %s: %s (named by %s): %s\n", b->cmd, path, b->from,
                strerror(errno));
        b->failed = 1;
        return;
    }
    if (!(g = client_geometry_from_file(b->cmd, path, "geo"))) {
        b->failed = 1;
        return;
    }
    json_object_del(g, "format");
    json_object_set_new(g, "name", json_string(n));
    json_array_append_new(b->files, g);
}

int client_geometry_add_dir(const char *cmd, json_t *g, const char *main_path, const char *dir)
{
    const char *slash = strrchr(main_path, '/');
    struct bundle_scan b = {cmd, dir, NULL, json_array(), slash ? slash + 1 : main_path, 0};
    char err[512];
    size_t i;

    if (!b.files) {
        fprintf(stderr, "meshtune %s: out of memory\n", cmd);
        return -1;
    }
    /* The main file, then each file added, which may name others in turn. */
    for (i = 0; !b.failed; i++) {
        const json_t *f = i ? json_array_get(b.files, i - 1) : g;
        const char *text = json_string_value(json_object_get(f, "content"));
        if (i && !f)
            break;
        b.from = i ? json_string_value(json_object_get(f, "name")) : main_path;
        if (text && geo_file_refs(text, json_string_length(json_object_get(f, "content")),
                                  bundle_ref, &b, err, sizeof err) != 0 && !i) {
            fprintf(stderr, "meshtune %s: %s: %s\n", cmd, main_path, err);
            b.failed = 1;
        }
    }
    if (b.failed) {
        json_decref(b.files);
        return -1;
    }
    if (json_array_size(b.files)) {
        json_object_set_new(g, "name", json_string(b.main_name));
        json_object_set_new(g, "files", b.files);
    } else {
        json_decref(b.files);
    }
    return 0;
}

const char *client_term_label(char *buf, size_t len, const json_t *term)
{
    const char *name = json_string_value(json_object_get(term, "name"));
    const json_t *region = json_object_get(term, "region");
    if (json_is_integer(region))
        snprintf(buf, len, "%s[%" JSON_INTEGER_FORMAT "]", name ? name : "?",
                 json_integer_value(region));
    else
        snprintf(buf, len, "%s", name ? name : "?");
    return buf;
}

size_t client_term_lines(const json_t *breakdown, char (*lines)[96], size_t max)
{
    const json_t *terms = json_object_get(breakdown, "terms"), *t;
    size_t i, n = 0;
    json_array_foreach(terms, i, t) {
        char label[64], w[32], v[32], c[32];
        if (n == max)
            break;
        snprintf(lines[n++], 96, "%-18s %s x %s = %s",
                 client_term_label(label, sizeof label, t),
                 client_num(w, sizeof w, json_object_get(t, "weight")),
                 client_num(v, sizeof v, json_object_get(t, "value")),
                 client_num(c, sizeof c, json_object_get(t, "contribution")));
    }
    return n;
}

const char *client_num(char *buf, size_t len, const json_t *v)
{
    if (json_is_integer(v))
        snprintf(buf, len, "%" JSON_INTEGER_FORMAT, json_integer_value(v));
    else if (json_is_number(v))
        snprintf(buf, len, "%.6g", json_number_value(v));
    else if (json_is_boolean(v))
        snprintf(buf, len, "%s", json_is_true(v) ? "true" : "false");
    else if (json_is_string(v))
        snprintf(buf, len, "%s", json_string_value(v));
    else
        snprintf(buf, len, "-");
    return buf;
}

static void duration(char *buf, size_t len, double s)
{
    if (!(s >= 0) || !isfinite(s))
        snprintf(buf, len, "-");
    else if (s < 60)
        snprintf(buf, len, "%.1fs", s);
    else if (s < 3600)
        snprintf(buf, len, "%dm%02ds", (int)(s / 60), (int)fmod(s, 60));
    else
        snprintf(buf, len, "%dh%02dm", (int)(s / 3600), (int)fmod(s / 60, 60));
}

void client_format_progress(char *buf, size_t len, const json_t *p)
{
    char best[32], el[32], eta[32], gen[32], evals[48];
    json_int_t g = json_integer_value(json_object_get(p, "generation"));
    json_int_t mg = json_integer_value(json_object_get(p, "max_generations"));
    /* The budget counts evaluations, meshed now or found in the store (older daemons only
     * sent "meshes"). */
    const json_t *je = json_object_get(p, "evaluations");
    json_int_t m = json_integer_value(je ? je : json_object_get(p, "meshes"));
    json_int_t mi = json_integer_value(json_object_get(p, "max_iterations"));
    double elapsed = json_number_value(json_object_get(p, "elapsed_s"));

    /* A generation holds at least one evaluation, so a generation limit at or above the
     * evaluation budget can never end the job (the guided preset's 10000 only bounds its loop):
     * printing it would only suggest a run far longer than the budget allows. */
    if (mg > 0 && (mi <= 0 || mg < mi))
        snprintf(gen, sizeof gen, "%" JSON_INTEGER_FORMAT "/%" JSON_INTEGER_FORMAT, g, mg);
    else
        snprintf(gen, sizeof gen, "%" JSON_INTEGER_FORMAT, g);
    if (mi > 0)
        snprintf(evals, sizeof evals, "%" JSON_INTEGER_FORMAT "/%" JSON_INTEGER_FORMAT, m, mi);
    else
        snprintf(evals, sizeof evals, "%" JSON_INTEGER_FORMAT, m);
    duration(el, sizeof el, json_object_get(p, "elapsed_s") ? elapsed : NAN);
    /* ETA from the evaluation budget: the GA may stop earlier (convergence), never later */
    duration(eta, sizeof eta, mi > 0 && m > 0 && m <= mi ? elapsed / (double)m * (double)(mi - m)
                                                         : NAN);
    snprintf(buf, len,
             "gen %s  evals %s  meshed %" JSON_INTEGER_FORMAT "  cached %" JSON_INTEGER_FORMAT
             "  failures %" JSON_INTEGER_FORMAT "  best %s  elapsed %s  ETA %s",
             gen, evals, json_integer_value(json_object_get(p, "meshes")),
             json_integer_value(json_object_get(p, "cached")),
             json_integer_value(json_object_get(p, "failures")),
             client_num(best, sizeof best, json_object_get(p, "best_score")), el, eta);
}
