/* cmd_info.c: the read-only commands of `meshtune` about the daemon and its history —
 * server, adapters, history. */
#include "../util/sha256.h"
#include "client.h"

#include <stdlib.h>
#include <string.h>

/* Common options only (plus --help); returns -1 on a usage error, 1 after --help. */
static int simple_args(const char *cmd, int argc, char **argv, struct client_opts *o,
                       const char *usage)
{
    if (client_wants_help(argc, argv)) {
        printf("usage: %s\n" CLIENT_CONNECT_HELP, usage);
        return 1;
    }
    return client_parse_job_args(cmd, argc, argv, o, NULL, 0, usage);
}

int cmd_server(int argc, char **argv)
{
    struct client_opts o = {0};
    json_t *r = NULL;
    int rc = simple_args("server", argc, argv, &o,
                         "meshtune server [--connect ADDR] [--token-file FILE] [--json]");

    if (rc)
        return rc < 0 ? EXIT_USAGE : EXIT_OK;
    if ((rc = client_connect_call("server", &o, "server.info", NULL, &r)) == EXIT_OK) {
        if (o.json) {
            client_print_json(r);
        } else {
            const json_t *jobs = json_object_get(r, "jobs"), *lim = json_object_get(r, "limits");
            const char *key;
            json_t *v;
            size_t i;
            char b[32];
            printf("%s %s (protocol %s), up %s s%s\n",
                   json_string_value(json_object_get(r, "name")) ?: "meshtuned",
                   json_string_value(json_object_get(r, "version")) ?: "?",
                   client_num(b, sizeof b, json_object_get(r, "protocol")),
                   client_num(b + 16, 16, json_object_get(r, "uptime_s")),
                   json_is_true(json_object_get(r, "shutting_down")) ? ", shutting down" : "");
            printf("adapters:");
            json_array_foreach(json_object_get(r, "adapters"), i, v)
                printf(" %s", json_string_value(v));
            printf("\njobs:");
            json_object_foreach((json_t *)jobs, key, v)
                printf(" %s %s", key, client_num(b, sizeof b, v));
            printf("\nlimits:");
            json_object_foreach((json_t *)lim, key, v)
                printf(" %s=%s", key, client_num(b, sizeof b, v));
            printf("\n");
        }
    }
    json_decref(r);
    return rc;
}

static void print_param(const json_t *p, const json_t *recommended)
{
    char lo[32], hi[32], d[32];
    const char *type = json_string_value(json_object_get(p, "type"));
    const char *name = json_string_value(json_object_get(p, "name"));
    char range[160] = "";
    size_t i;
    json_t *v;
    int rec = 0;

    json_array_foreach(recommended, i, v)
        rec |= name && !strcmp(json_string_value(json_object_get(v, "name")) ?: "", name);
    if (type && !strcmp(type, "categorical")) {
        size_t used = 0;
        json_array_foreach(json_object_get(p, "values"), i, v)
            used += (size_t)snprintf(range + used, used < sizeof range ? sizeof range - used : 0,
                                     "%s%s", i ? "," : "{", client_num(lo, sizeof lo, v));
        if (used < sizeof range - 1)
            strcat(range, "}");
    } else if (type && strcmp(type, "bool")) {
        snprintf(range, sizeof range, "[%s, %s]", client_num(lo, sizeof lo, json_object_get(p, "min")),
                 client_num(hi, sizeof hi, json_object_get(p, "max")));
    }
    printf("  %c %-34s %-11s %-24s default %s\n", rec ? '*' : ' ', name ? name : "?",
           type ? type : "?", range, client_num(d, sizeof d, json_object_get(p, "default")));
}

/* One start design as --set would write its values: NAME=VALUE, a relative length NAME=RS. */
static void print_start(size_t i, const json_t *start)
{
    const char *name;
    const json_t *v;
    char num[32];
    printf("  start %zu:", i + 1);
    json_object_foreach((json_t *)start, name, v) {
        const json_t *r = json_object_get(v, "relative");
        printf(" %s=%s%s", name, client_num(num, sizeof num, r ? r : v), r ? "S" : "");
    }
    printf("\n");
}

int cmd_adapters(int argc, char **argv)
{
    struct client_opts o = {0};
    json_t *r = NULL;
    int rc = simple_args("adapters", argc, argv, &o,
                         "meshtune adapters [--connect ADDR] [--token-file FILE] [--json]\n"
                         "  each adapter's parameters; * marks the default design variables;\n"
                         "  then the start designs a guided job tries first (RS: R times the size S)");

    if (rc)
        return rc < 0 ? EXIT_USAGE : EXIT_OK;
    if ((rc = client_connect_call("adapters", &o, "adapters.list", NULL, &r)) == EXIT_OK) {
        if (o.json) {
            client_print_json(r);
        } else {
            size_t i, k;
            json_t *a, *p;
            json_array_foreach(json_object_get(r, "adapters"), i, a) {
                const json_t *f;
                const char *error = json_string_value(json_object_get(a, "error"));
                if (error) { /* a registry entry that cannot serve */
                    printf("%s%s  unavailable: %s\n", i ? "\n" : "",
                           json_string_value(json_object_get(a, "name")) ?: "?", error);
                    continue;
                }
                printf("%s%s %s", i ? "\n" : "", json_string_value(json_object_get(a, "name")),
                       json_string_value(json_object_get(a, "version")) ?: "");
                json_array_foreach(json_object_get(a, "formats"), k, f)
                    printf("%s%s", k ? " " : "  formats: ", json_string_value(f) ?: "?");
                printf("\n");
                json_array_foreach(json_object_get(a, "parameters"), k, p)
                    print_param(p, json_object_get(a, "recommended"));
                json_array_foreach(json_object_get(a, "starts"), k, p)
                    print_start(k, p);
            }
        }
    }
    json_decref(r);
    return rc;
}

int cmd_history(int argc, char **argv)
{
    struct client_history h;
    json_t *r = NULL;
    int rc;

    if (client_wants_help(argc, argv)) {
        client_history_usage(stdout);
        return EXIT_OK;
    }
    if ((rc = client_history_args(argc, argv, &h)) != EXIT_OK)
        return rc;
    if (sha256_is_hex(h.geometry)) {
        json_object_set_new(h.params, "geometry", json_string(h.geometry));
    } else {
        json_t *g = client_geometry_from_file("history", h.geometry, NULL);
        if (!g || (h.geometry_dir &&
                   client_geometry_add_dir("history", g, h.geometry, h.geometry_dir) != 0)) {
            json_decref(g);
            rc = EXIT_FILE;
            goto out;
        }
        json_object_set_new(h.params, "geometry", g);
    }
    rc = client_connect_call("history", &h.o, "history.query", json_incref(h.params), &r);
    if (rc != EXIT_OK)
        goto out;
    if (h.o.json) {
        client_print_json(r);
    } else if (h.csv) {
        client_history_csv(stdout, r);
    } else {
        size_t i;
        json_t *ev;
        char s[32];
        printf("geometry %s  adapter %s  %s evaluations\n",
               json_string_value(json_object_get(r, "geometry")) ?: "?",
               json_string_value(json_object_get(r, "adapter")) ?: "?",
               client_num(s, sizeof s, json_object_get(r, "count")));
        json_array_foreach(json_object_get(r, "evaluations"), i, ev) {
            char *p = json_dumps(json_object_get(ev, "params"), JSON_COMPACT);
            const json_t *a = json_object_get(ev, "area");
            const char *name = json_string_value(json_object_get(a, "name"));
            if (name && !*name)
                name = NULL; /* an area without a physical name */
            printf("%10s  %-6s  ", client_num(s, sizeof s, json_object_get(ev, "score")),
                   json_string_value(json_object_get(ev, "status")) ?: "?");
            if (json_is_object(a))
                printf("area %" JSON_INTEGER_FORMAT "%s%s%s  ",
                       json_integer_value(json_object_get(a, "surface")), name ? " (" : "",
                       name ? name : "", name ? ")" : "");
            printf("%s", p ? p : "");
            if (json_is_string(json_object_get(ev, "reason")))
                printf("  (%s)", json_string_value(json_object_get(ev, "reason")));
            printf("\n");
            free(p);
        }
    }
out:
    client_history_free(&h);
    json_decref(r);
    return rc;
}
