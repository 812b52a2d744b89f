/* watch.c: `meshtune watch JOB` — follows a job's job.progress notifications until job.done,
 * saying when it pauses and resumes (job.state). On a terminal one line is redrawn in place (\r);
 * piped, every evaluation is a plain line so logs and scripts can read it. */
#include "client.h"

#include <string.h>
#include <time.h>
#include <unistd.h>

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static int done_status(const char *state)
{
    return state && !strcmp(state, "done") ? EXIT_OK : EXIT_JOB;
}

static void print_done(const json_t *p, int tty)
{
    char b[32];
    if (tty)
        printf("\n");
    printf("job %" JSON_INTEGER_FORMAT " %s", json_integer_value(json_object_get(p, "job")),
           json_string_value(json_object_get(p, "state")) ?: "ended");
    if (json_is_string(json_object_get(p, "stop_reason")))
        printf(" (%s)", json_string_value(json_object_get(p, "stop_reason")));
    printf("  best %s\n", client_num(b, sizeof b, json_object_get(p, "best_score")));
}

/* A job (or one of its areas, `area` not NULL) paused for `why`, or (why NULL) running again. */
static void print_state(long long job, const char *area, const char *why, int tty)
{
    printf("%sjob %lld%s%s  ", tty ? "\r\033[K" : "", job, area ? "  area " : "",
           area ? area : "");
    if (why)
        printf("paused: %s (it resumes by itself once writes work again)\n", why);
    else
        printf("resumed\n");
}

int client_watch(const char *cmd, struct rpc_client *c, long long job, int json)
{
    struct rpc_error e = {0};
    json_t *r = NULL;
    int tty = !json && isatty(STDOUT_FILENO);
    int rc = client_call(cmd, c, "job.watch", json_pack("{s:I}", "job", (json_int_t)job), &r);
    json_int_t max_generations = 0, max_iterations = 0;
    double start = now_s(), elapsed0 = 0;
    char line[512];

    if (rc != EXIT_OK)
        return rc;
    if (json) {
        client_print_json(r);
    } else {
        const json_t *p = json_object_get(r, "progress");
        max_generations = json_integer_value(json_object_get(p, "max_generations"));
        max_iterations = json_integer_value(json_object_get(p, "max_iterations"));
        elapsed0 = json_number_value(json_object_get(p, "elapsed_s"));
        client_format_progress(line, sizeof line, p);
        printf(tty ? "\rjob %lld  %s\033[K" : "job %lld  %s\n", job, line);
        if (json_is_string(json_object_get(r, "paused_reason")))
            print_state(job, NULL, json_string_value(json_object_get(r, "paused_reason")), tty);
    }
    fflush(stdout);
    json_decref(r);

    for (;;) {
        json_t *msg, *params;
        const char *method;
        if (rpc_client_next(c, &msg, &method, &params, &e) < 0) {
            if (tty)
                printf("\n");
            fprintf(stderr, "meshtune %s: %s\n", cmd, e.message);
            return EXIT_UNREACHABLE;
        }
        if (json_integer_value(json_object_get(params, "job")) != job) {
            json_decref(msg);
            continue;
        }
        if (!strcmp(method, "job.done")) {
            rc = done_status(json_string_value(json_object_get(params, "state")));
            if (json)
                client_print_json(msg);
            else
                print_done(params, tty);
            json_decref(msg);
            fflush(stdout);
            return rc;
        }
        if (!strcmp(method, "job.progress")) {
            if (json) {
                client_print_json(msg);
            } else {
                /* What a notification leaves out comes from the watch answer (limits) or
                 * from our own clock (elapsed since that answer). */
                if (!json_object_get(params, "max_generations") && max_generations)
                    json_object_set_new(params, "max_generations",
                                        json_integer(max_generations));
                if (!json_object_get(params, "max_iterations") && max_iterations)
                    json_object_set_new(params, "max_iterations", json_integer(max_iterations));
                if (!json_object_get(params, "elapsed_s"))
                    json_object_set_new(params, "elapsed_s",
                                        json_real(elapsed0 + now_s() - start));
                client_format_progress(line, sizeof line, params);
                /* An area job forwards each area's progress: say which area. */
                const json_t *area = json_object_get(params, "area");
                if (area) {
                    char tagged[96];
                    const char *an = json_string_value(json_object_get(area, "name"));
                    size_t n = (size_t)snprintf(tagged, sizeof tagged, "area %.40s (job %"
                                                JSON_INTEGER_FORMAT ")  ", an && *an ? an : "?",
                                                json_integer_value(json_object_get(area, "job")));
                    if (n < sizeof tagged && n + strlen(line) < sizeof line) {
                        memmove(line + n, line, strlen(line) + 1);
                        memcpy(line, tagged, n);
                    }
                }
                if (tty) {
                    printf("\rjob %lld  %s\033[K", job, line);
                } else {
                    char s[32];
                    const char *status = json_string_value(json_object_get(params, "status"));
                    const char *clone = json_string_value(json_object_get(params, "clone"));
                    printf("job %lld  #%" JSON_INTEGER_FORMAT "  %s  score %s%s%s  %s\n", job,
                           json_integer_value(json_object_get(params, "seq")),
                           status ? status : "?",
                           client_num(s, sizeof s, json_object_get(params, "score")),
                           clone ? "  clone:" : "", clone ? clone : "", line);
                }
            }
            fflush(stdout);
        }
        if (!strcmp(method, "job.state")) {
            const char *state = json_string_value(json_object_get(params, "state"));
            const char *why = json_string_value(json_object_get(params, "paused_reason"));
            const char *an = json_string_value(
                json_object_get(json_object_get(params, "area"), "name"));
            if (json)
                client_print_json(msg);
            else
                print_state(job, an, state && !strcmp(state, "paused") ? (why ? why : "?") : NULL,
                            tty);
            fflush(stdout);
        }
        json_decref(msg);
    }
}

int cmd_watch(int argc, char **argv)
{
    static const char usage[] =
        "meshtune watch JOB [--connect ADDR] [--token-file FILE] [--json]";
    struct client_opts o = {0};
    struct rpc_client c;
    long long job;
    int rc;

    if (client_wants_help(argc, argv)) {
        printf("usage: %s\n  follows the job until it ends: a live line on a terminal "
               "(generation,\n  meshes/max, clones, failures, best score, elapsed, ETA), "
               "one line per\n  evaluation when piped, JSON lines with --json\n"
               "  exit 0 when the job is done, 5 if it failed or was cancelled\n"
               CLIENT_CONNECT_HELP, usage);
        return EXIT_OK;
    }
    if (client_parse_job_args("watch", argc, argv, &o, &job, 1, usage) < 0)
        return EXIT_USAGE;
    if ((rc = client_connect("watch", &o, &c)) != EXIT_OK)
        return rc;
    rc = client_watch("watch", &c, job, o.json);
    rpc_client_close(&c);
    return rc;
}
