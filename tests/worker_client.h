/* worker_client.h: test helper — starts a real worker binary with pipes and exchanges JSON
 * lines with it, as the pool does. Header-only so every worker test can include it. */
#ifndef TESTS_WORKER_CLIENT_H
#define TESTS_WORKER_CLIENT_H

#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include <jansson.h>

struct worker_client {
    pid_t pid;
    FILE *to, *from;
};

/* Path of a binary in $BUILD (default "build"), into buf. */
static inline const char *worker_client_bin(const char *name, char *buf, size_t len)
{
    const char *build = getenv("BUILD");
    snprintf(buf, len, "%s/%s", build && *build ? build : "build", name);
    return buf;
}

/* Starts argv[0] with argv; returns 0 or -1. */
static inline int worker_client_start(struct worker_client *c, char *const argv[])
{
    int in[2], out[2];
    if (pipe(in) || pipe(out))
        return -1;
    c->pid = fork();
    if (c->pid < 0)
        return -1;
    if (c->pid == 0) {
        dup2(in[0], 0);
        dup2(out[1], 1);
        close(in[0]);
        close(in[1]);
        close(out[0]);
        close(out[1]);
        execv(argv[0], argv);
        _exit(127);
    }
    close(in[0]);
    close(out[1]);
    c->to = fdopen(in[1], "w");
    c->from = fdopen(out[0], "r");
    signal(SIGPIPE, SIG_IGN);
    return c->to && c->from ? 0 : -1;
}

/* Starts the worker binary `name` of $BUILD with up to two options (NULL for none), for a
 * suite's init. Its ASAN_OPTIONS matter only in sanitizer builds (make check): libgmsh's
 * allocations outlive gmshFinalize (leak detection off), and a mesher's crash must reach the
 * worker as the real signal, not as ASan's report followed by exit(1) (handle_segv=0). */
static inline int worker_client_start_binary(struct worker_client *c, const char *name,
                                             const char *opt, const char *value)
{
    char bin[512];
    char *argv[] = {(char *)worker_client_bin(name, bin, sizeof bin), (char *)opt,
                    (char *)value, NULL};
    setenv("ASAN_OPTIONS", "detect_leaks=0:handle_segv=0", 0);
    return worker_client_start(c, argv);
}

/* Sends one raw line (a newline is added). */
static inline void worker_client_send_raw(struct worker_client *c, const char *line)
{
    fputs(line, c->to);
    fputc('\n', c->to);
    fflush(c->to);
}

/* Reads one answer line; returns a new reference or NULL at EOF / bad JSON. */
static inline json_t *worker_client_read(struct worker_client *c)
{
    char *line = NULL;
    size_t cap = 0;
    ssize_t n = getline(&line, &cap, c->from);
    json_t *j = NULL;
    if (n > 0) {
        json_error_t je;
        j = json_loadb(line, (size_t)n, 0, &je);
    }
    free(line);
    return j;
}

/* Sends `req` (borrowed) and returns the answer (new reference). */
static inline json_t *worker_client_call(struct worker_client *c, json_t *req)
{
    char *s = json_dumps(req, JSON_COMPACT);
    worker_client_send_raw(c, s);
    free(s);
    return worker_client_read(c);
}

/* Closes stdin and waits; returns the exit status as waitpid gives it. */
static inline int worker_client_stop(struct worker_client *c)
{
    int status = -1;
    if (c->to)
        fclose(c->to);
    if (c->from)
        fclose(c->from);
    c->to = c->from = NULL;
    while (waitpid(c->pid, &status, 0) < 0 && errno == EINTR)
        ;
    return status;
}

/* Makes an empty file from `templ` ("/tmp/name-XXXXXX.msh", its last `suffix` characters
 * kept) for a worker to write a mesh into; the name is written back into templ. 0 or -1. */
static inline int worker_client_temp_file(char *templ, int suffix)
{
    int fd = mkstemps(templ, suffix);
    if (fd < 0)
        return -1;
    close(fd);
    return 0;
}

static inline const char *answer_status(json_t *a)
{
    const char *s = json_string_value(json_object_get(a, "status"));
    return s ? s : "(none)";
}

static inline const char *answer_reason(json_t *a)
{
    const char *s = json_string_value(json_object_get(a, "reason"));
    return s ? s : "";
}

#endif
