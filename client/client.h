/* client.h: what the daemon-talking subcommands of `meshtune` share — exit codes, the
 * connection options every command takes, argument parsers and output helpers
 * (client/common.c). The commands themselves are in cmd_job.c, cmd_info.c and watch.c. */
#ifndef CLIENT_CLIENT_H
#define CLIENT_CLIENT_H

#include <stddef.h>
#include <stdio.h>

#include <jansson.h>

#include "rpc_client.h"

/* Exit statuses (documented in `meshtune --help`). */
enum {
    EXIT_OK = 0,
    EXIT_USAGE = 1,       /* bad arguments */
    EXIT_FILE = 2,        /* a local file could not be read or written */
    EXIT_UNREACHABLE = 3, /* no daemon at the address, or the connection broke */
    EXIT_DAEMON = 4,      /* the daemon answered an error */
    EXIT_JOB = 5          /* the job failed or was cancelled (watch, result) */
};

/* Options every daemon command takes. */
struct client_opts {
    const char *connect;    /* --connect; NULL: $MESHTUNE_CONNECT or the default */
    const char *token_file; /* --token-file; NULL: $MESHTUNE_TOKEN_FILE */
    int json;               /* --json: print the raw result object */
};

/* If argv[*i] is one of the common options, consumes it (and its value) and returns 1; 0 if
 * it is not; -1 with a message on stderr when its value is missing. */
int client_common_opt(const char *cmd, int argc, char **argv, int *i, struct client_opts *o);
/* The same for --connect and --token-file only: commands whose output is a picture, not JSON. */
int client_connection_opt(const char *cmd, int argc, char **argv, int *i,
                          struct client_opts *o);
/* Is arg the option `name`, alone or as name=VALUE? */
int client_opt_is(const char *arg, const char *name);
/* The value of option argv[*i] ("--size 2" or "--size=2"), advancing *i; NULL + message. */
const char *client_opt_value(const char *cmd, int argc, char **argv, int *i);

/* The --help lines of the common options. */
#define CLIENT_CONNECT_HELP                                                                    \
    "  --connect HOST:PORT|unix:PATH   daemon address ($MESHTUNE_CONNECT, default "           \
    RPC_CLIENT_DEFAULT_CONNECT ")\n"                                                           \
    "  --token-file FILE               token for a non-loopback daemon ($MESHTUNE_TOKEN_FILE)\n" \
    "  --json                          print the daemon's raw result object\n"

/* Is -h or --help among argv[1..]? */
int client_wants_help(int argc, char **argv);
/* The arguments of a command that takes the common options and at most one JOB: *job is 0
 * when it is absent (a usage error when job_required); `job` NULL: no JOB at all. Returns 0,
 * or -1 after a message that shows `usage`. --help is the caller's (client_wants_help). */
int client_parse_job_args(const char *cmd, int argc, char **argv, struct client_opts *o,
                          long long *job, int job_required, const char *usage);

/* Connects (message on stderr on failure) and returns 0 or an exit status. */
int client_connect(const char *cmd, const struct client_opts *o, struct rpc_client *c);
/* One call and its exit status: prints the daemon's error or the transport failure. */
int client_call(const char *cmd, struct rpc_client *c, const char *method, json_t *params,
                json_t **result);
/* Connects, makes one call and closes: client_connect + client_call. Steals `params` (may be
 * NULL), also when it fails; *result is a new reference on EXIT_OK. */
int client_connect_call(const char *cmd, const struct client_opts *o, const char *method,
                        json_t *params, json_t **result);
/* Writes a picture or report through `draw` (0 or a negative errno, with a message in err) to
 * `path`, or to stdout when it is NULL or "-"; says on stderr which file it wrote. Returns an
 * exit status: EXIT_USAGE when draw says -EINVAL, EXIT_FILE for any other failure. */
int client_write_output(const char *cmd, const char *path,
                        int (*draw)(FILE *f, void *data, char *err, size_t errlen), void *data);
/* Prints a result object as one JSON line on stdout (the --json output). */
void client_print_json(const json_t *j);

/* Parsers: each returns 0, or -1 with a message "meshtune CMD: ..." on stderr. */
/* "NAME", "NAME=MIN:MAX[:BITS]", "NAME=MINS:MAXS[:BITS]" (a length as fractions of the size
 * S: {"relative": true, "min", "max"}; both ends or neither) or "NAME=V1,V2,..." (categorical
 * values) into a variable object (new reference in *out). */
int client_parse_var(const char *cmd, const char *arg, json_t **out);
/* "NAME=VALUE" (a number, true or false, or RS: {"relative": R}) into fixed[NAME]. */
int client_parse_set(const char *cmd, const char *arg, json_t *fixed);
int client_parse_number(const char *cmd, const char *opt, const char *s, double *out);
int client_parse_int(const char *cmd, const char *opt, const char *s, long long min,
                     long long max, long long *out);
int client_parse_job(const char *cmd, const char *s, long long *job);
/* x as a JSON integer when it is one (the protocol's spelling of 5, not 5.0), else a real.
 * New reference. */
json_t *client_number_json(double x);

/* job_args.c: the command lines of submit and history as the params of job.submit and
 * history.query. Every function that returns an exit status prints its message first. */

/* "a=1,b=2" into a new object {"a": 1, "b": 2} (what the names mean is for whoever reads it:
 * metric_settings_from_json for --weights and --typical), or NULL after a message naming opt
 * and the bad pair. */
json_t *client_parse_pairs(const char *cmd, const char *opt, const char *s);

/* The metric options submit and history share. */
struct client_metric_args {
    const char *file; /* --metric FILE (borrowed from argv): its fields under the options */
    json_t *opts;     /* --size, --max-edge, --max-span-deg, --weights, --typical in the
                         protocol's spelling (owned) */
};
void client_metric_args_init(struct client_metric_args *m);
void client_metric_args_free(struct client_metric_args *m);
/* If argv[*i] is a metric option, consumes it and its value and returns 1; 0 if it is not;
 * -1 after a message naming the option and the bad value. --max-edge takes L, RS (R times
 * the size: {"relative": R}) or none (null); --weights a set's name or NAME=W,...; --typical
 * NAME=V,... */
int client_metric_opt(const char *cmd, int argc, char **argv, int *i,
                      struct client_metric_args *m);
/* The metric settings object: the file's fields with the options over them (a weights or
 * typical group given both ways merged field by field), judged by metric_settings_from_json.
 * *out is a new reference, or NULL when nothing was given. Returns EXIT_OK, EXIT_FILE (the
 * file is unreadable, not JSON or not metric settings) or EXIT_USAGE (an option's value is
 * refused). */
int client_metric_build(const char *cmd, const struct client_metric_args *m, json_t **out);
/* "KEY=VALUE" of ga.overrides into overrides[KEY], typed and ranged as job.submit takes it;
 * opt names the option in messages. 0, or -1 after a message. */
int client_parse_ga(const char *cmd, const char *opt, const char *arg, json_t *overrides);

/* sweep_args.c: --sweep extrude:DX,DY,DZ[:LAYERS][:SCORE] |
 * revolve:AX,AY,AZ:PX,PY,PZ:ANGLE[:LAYERS][:SCORE] (LAYERS: N, or RS for layers of R times the
 * size; SCORE: seed or volume) as job.submit's "sweep". New reference, or NULL after a
 * message. */
json_t *client_parse_sweep(const char *cmd, const char *arg);

struct client_submit {
    struct client_opts o;
    const char *geometry, *format; /* borrowed from argv */
    const char *geometry_dir;      /* --geometry-dir: the folder of a bundle's files */
    int watch;
    json_t *params; /* job.submit params without geometry (owned) */
};
void client_submit_usage(FILE *f);
/* Parses `meshtune submit ...` (argv[0] is "submit"; --help is the caller's). Returns EXIT_OK
 * with a->params to free with client_submit_free, or an exit status (nothing to free). */
int client_submit_args(int argc, char **argv, struct client_submit *a);
void client_submit_free(struct client_submit *a);
/* Does the job fix a parameter (--set) without naming its variables (--var)? Then the
 * recommended set, less the fixed ones, must be sent as its variables: the daemon refuses a
 * parameter that is both. */
int client_submit_needs_recommended(const json_t *params);
/* Sets params.variables from an adapters.list result: the job's adapter's recommended
 * variables less those in params.fixed (and less relative ones without a size, as the daemon
 * does), when --set fixes at least one of them. EXIT_OK, or EXIT_USAGE when --set fixes them
 * all. */
int client_submit_recommended(const char *cmd, json_t *params, const json_t *adapters);

struct client_history {
    struct client_opts o;
    const char *geometry; /* a file or a sha256 (borrowed from argv) */
    const char *geometry_dir; /* --geometry-dir: the folder of a bundle's files */
    int csv;
    json_t *params; /* history.query params without geometry (owned) */
};
void client_history_usage(FILE *f);
/* As client_submit_args, for `meshtune history ...`. */
int client_history_args(int argc, char **argv, struct client_history *h);
void client_history_free(struct client_history *h);
/* A history.query result as CSV: "score,status,PARAM,..." then one row per evaluation, in the
 * daemon's order; the parameters are every one any row has. */
void client_history_csv(FILE *f, const json_t *result);

/* Reads a geometry file into the protocol's geometry object {format, content |
 * content_base64} (text when it is UTF-8 without NULs, base64 otherwise). `format` NULL
 * takes the file's extension, lowercased (whether the adapter reads it is the daemon's to
 * say). Returns a new reference, or NULL with a message on stderr. */
json_t *client_geometry_from_file(const char *cmd, const char *path, const char *format);
/* --geometry-dir DIR: the files of DIR that the script in `g` (client_geometry_from_file of
 * main_path) names with Merge, Include or ShapeFromFile, and those they name in turn, join it
 * as a bundle (g's "name" and "files", proto/PROTOCOL.md). A file named but missing is an
 * error. Returns 0, or -1 with a message on stderr. */
int client_geometry_add_dir(const char *cmd, json_t *g, const char *main_path, const char *dir);

/* Text helpers. */
const char *client_num(char *buf, size_t len, const json_t *v); /* "4.1203", "-" for null */
/* The label of one entry of a score breakdown's "terms" ("pattern", "thickness[0]": a
 * regional term with its index in metric.regions), into buf. */
const char *client_term_label(char *buf, size_t len, const json_t *term);
/* The weighted terms of a score breakdown as text lines "pattern  3 x 0.52 = 1.56", one per
 * entry of breakdown.terms (they add up to its total), at most `max`; returns how many. A
 * breakdown without "terms" (stored by an older daemon) gives 0. */
size_t client_term_lines(const json_t *breakdown, char (*lines)[96], size_t max);
/* The live progress line "gen 3/20  evals 25/50  meshed 21  cached 4  failures 1  best 4.12
 * elapsed 10.0s  ETA 10.0s" from a progress-like object (job.get progress or job.progress
 * params). The generation limit is left out when it cannot bind before the evaluation budget
 * ("gen 3  evals 25/90 ..."). */
void client_format_progress(char *buf, size_t len, const json_t *p);
/* cmd_study.c: a study's progress line instead of the GA's, from job.get's answer `job` and
 * the job's trajectory (fetched on `c`): "study X (x: ...) by Y (y: ...)  points 5/12 ...".
 * EXIT_OK with the line in buf (buf untouched when the job is not a study), or the exit
 * status of the failed job.trajectory call. */
int client_study_progress(const char *cmd, struct rpc_client *c, const json_t *job, char *buf,
                          size_t len);

/* The commands themselves are declared in commands.h. */
#include "commands.h"

/* watch.c: follows job `job` on an open connection until job.done; used by watch and
 * submit --watch. Returns the exit status. */
int client_watch(const char *cmd, struct rpc_client *c, long long job, int json);

#endif
