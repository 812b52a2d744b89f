/* worker.c: the mesher worker process — the JSON-lines protocol of adapters/PROTOCOL.md, the
 * geometry cache, limits, and scoring with mesh/metric. Linked with exactly one adapter.
 *
 * Every evaluation runs in a child forked from the worker after the geometry is loaded: the
 * child meshes, scores, writes the mesh file if asked, sends its answer through a pipe and
 * exits. That gives each evaluation the same starting state (the mesher cannot carry anything
 * from one request to the next), confines a crash to one evaluation, and lets the worker apply
 * the memory limit (RLIMIT_AS in the child) and the timeout (SIGKILL of the child) itself.
 * (A child may serve the next request instead of exiting only for settings the adapter
 * declares reusable: measured to mesh there as in a fresh child; worker_zygote.c.)
 *
 * This file is the program: its arguments, the protocol channel and the line loop, and the small
 * I/O helpers the other worker files share (worker_int.h says which file does what).
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <jansson.h>

#include "../util/batch.h"
#include "../util/file.h"
#include "adapter.h"
#include "fork_guard.h"
#include "sandbox.h"
#include "space.h"
#include "worker_int.h"

double worker_now_ms(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e3 + ts.tv_nsec / 1e6;
}

void worker_log(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fprintf(stderr, "meshtune-worker-%s: ", adapter_ops.name);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
}

/* Moves the protocol off descriptors 0 and 1: stdin becomes /dev/null and stdout goes to stderr,
 * so nothing a mesher library prints or reads (Gmsh's Printf, an interactive prompt) can corrupt
 * or consume the protocol. The private descriptors are close-on-exec: meshers the exec adapter
 * starts never inherit them. */
static int worker_claim_stdio(struct worker *w)
{
    int in = fcntl(0, F_DUPFD_CLOEXEC, 3), out = fcntl(1, F_DUPFD_CLOEXEC, 3);
    int null = open("/dev/null", O_RDONLY | O_CLOEXEC);
    if (in < 0 || out < 0 || null < 0 || dup2(null, 0) < 0 || dup2(2, 1) < 0)
        return -1;
    close(null);
    w->in = fdopen(in, "r");
    w->out = fdopen(out, "w");
    return w->in && w->out ? 0 : -1;
}

static void worker_send(struct worker *w, json_t *answer)
{
    char *s = json_dumps(answer, JSON_COMPACT | JSON_REAL_PRECISION(17));
    if (!s) {
        fputs("{\"status\":\"failed\",\"reason\":\"worker out of memory\"}\n", w->out);
    } else {
        fputs(s, w->out);
        fputc('\n', w->out);
        free(s);
    }
    fflush(w->out);
}
int worker_read_file(const char *path, char **buf, size_t *len, char *err, size_t errlen)
{
    int rc = file_read(path, WORKER_MAX_GEOMETRY_BYTES, buf, len);
    if (rc == -EFBIG)
        snprintf(err, errlen, "%s: larger than %u MiB", path, WORKER_MAX_GEOMETRY_BYTES >> 20);
    else if (rc == -ENOMEM)
        snprintf(err, errlen, "%s: out of memory reading it", path);
    else if (rc < 0)
        snprintf(err, errlen, "%s: %s", path, strerror(-rc));
    return rc < 0 ? -1 : 0;
}

/* Copies the string src into dst of len bytes, cut to fit. */
void worker_copy_str(char *dst, size_t len, const char *src)
{
    size_t n = strnlen(src, len - 1);
    memcpy(dst, src, n);
    dst[n] = '\0';
}

/* Reads exactly len bytes from fd before the deadline (ms on the monotonic clock; 0 = none).
 * Returns 0, -1 on EOF/error, -2 on timeout. */
int worker_read_until(int fd, void *buf, size_t len, double deadline)
{
    char *p = buf;
    while (len) {
        int left = -1;
        if (deadline > 0) {
            double d = deadline - worker_now_ms();
            if (d <= 0)
                return -2;
            left = (int)ceil(d);
        }
        struct pollfd pf = {fd, POLLIN, 0};
        int r = poll(&pf, 1, left);
        if (r < 0 && errno == EINTR)
            continue;
        if (r < 0)
            return -1;
        if (r == 0)
            return -2;
        ssize_t k = read(fd, p, len);
        if (k < 0 && errno == EINTR)
            continue;
        if (k <= 0)
            return -1;
        p += k;
        len -= (size_t)k;
    }
    return 0;
}
/* Reads one line of at most max_line bytes into *buf. Returns its length, -1 at end of input,
 * or -2 for a line that was too long (then consumed up to its newline). */
static ssize_t read_line(struct worker *w, char *buf)
{
    size_t n = 0;
    int c, too_long = 0;
    while ((c = getc_unlocked(w->in)) != EOF && c != '\n') {
        if (n < w->max_line)
            buf[n++] = (char)c;
        else
            too_long = 1;
    }
    if (c == EOF && n == 0 && !too_long)
        return -1;
    return too_long ? -2 : (ssize_t)n;
}

int worker_parse_u64(const char *s, uint64_t *out)
{
    char *end;
    errno = 0;
    unsigned long long v = strtoull(s, &end, 10);
    if (errno || end == s || *end || s[0] == '-')
        return -1;
    *out = v;
    return 0;
}
static void usage(void)
{
    fprintf(stderr, "usage: meshtune-worker-%s [--timeout-ms N] [--memory-limit BYTES] "
            "[--load-timeout-ms N] [--user NAME] [--space JSON] [--max-line BYTES] [--cache N] "
            "[--verbose] [--batch|--idle] [--nice N] "
            "[adapter options]\n"
            "Reads one JSON request per line on stdin, answers on stdout "
            "(adapters/PROTOCOL.md).\n", adapter_ops.name);
}
int main(int argc, char **argv)
{
    if (argc > 1 && !strcmp(argv[1], "--geometry-process"))
        return geometry_process_main(argc, argv);
    struct worker w = {0};
    w.timeout_ms = 30000;
    w.load_timeout_ms = 5000;
    w.max_line = WORKER_DEFAULT_MAX_LINE;
    w.cache_max = WORKER_DEFAULT_CACHE;
    const char *space_overrides = NULL;
    int batch = 0, batch_nice = 0, batch_pending;
    char err[1024] = "";
    int rest_argc = 1;
    char **rest = calloc((size_t)argc + 1, sizeof *rest);
    if (!rest)
        return 2;
    rest[0] = argv[0];
    /* A process group of its own before anything else, so that the daemon's kill(-pid) reaches
     * every process this worker starts (pool_worker.c). Not a session: the daemon's session is
     * where the workers' scheduling policy weighs against its loop. Started as a session leader
     * (a launcher's step), the worker leads its group already and the call fails harmlessly. */
    (void)setpgid(0, 0);
    for (int i = 1; i < argc; i++) {
        uint64_t v;
        const char *a = argv[i];
        int has_value = i + 1 < argc;
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage();
            return 0;
        } else if (!strcmp(a, "--timeout-ms") && has_value && !worker_parse_u64(argv[i + 1], &v) &&
                   v > 0 && v <= UINT_MAX) {
            w.timeout_ms = (unsigned)v;
            i++;
        } else if (!strcmp(a, "--load-timeout-ms") && has_value &&
                   !worker_parse_u64(argv[i + 1], &v) &&
                   v > 0 && v <= UINT_MAX) {
            w.load_timeout_ms = (unsigned)v;
            i++;
        } else if (!strcmp(a, "--user") && has_value && argv[i + 1][0]) {
            w.user = argv[++i];
        } else if (!strcmp(a, "--batch") || !strcmp(a, "--idle")) {
            /* --batch and --idle are the daemon's --worker-policy batch and idle (idle its
             * default; normal passes neither), --nice its --worker-nice: this worker, its
             * geometry processes, evaluation children and meshers become batch work (after
             * the arguments, while it has one thread). */
            batch = a[2] == 'i' ? BATCH_POLICY_IDLE : BATCH_POLICY_BATCH;
        } else if (!strcmp(a, "--nice") && has_value && !worker_parse_u64(argv[i + 1], &v) &&
                   v >= 1 && v <= 19) {
            batch_nice = (int)v;
            i++;
        } else if (!strcmp(a, "--verbose")) {
            /* The daemon's --verbose: the mesher may log its progress. An environment variable
             * because the geometry processes and meshers this worker starts inherit it. */
            setenv("MESHTUNE_VERBOSE", "1", 1);
        } else if (!strcmp(a, "--no-sandbox")) {
            /* For bench/bench_pool.c's measurement of what the sandbox costs; the registry has
             * no way to pass it (daemon/adapters_config.c builds every argument itself). */
            sandbox_disabled = 1;
        } else if (!strcmp(a, "--fresh-children")) {
            /* Every evaluation in a child of its own, none served by a child that meshed
             * before (worker_zygote.c): for the benchmarks' and tests' comparisons. */
            worker_fresh_children = 1;
        } else if (!strcmp(a, "--memory-limit") && has_value &&
                   !worker_parse_u64(argv[i + 1], &v)) {
            w.memory_limit = v;
            i++;
        } else if (!strcmp(a, "--max-line") && has_value && !worker_parse_u64(argv[i + 1], &v) &&
                   v >= 1024 && v <= (1u << 30)) {
            w.max_line = (size_t)v;
            i++;
        } else if (!strcmp(a, "--cache") && has_value && !worker_parse_u64(argv[i + 1], &v) &&
                   v >= 1 &&
                   v <= 1024) {
            w.cache_max = (size_t)v;
            i++;
        } else if (!strcmp(a, "--space") && has_value) {
            space_overrides = argv[++i];
        } else if (!strcmp(a, "--timeout-ms") || !strcmp(a, "--memory-limit") ||
                   !strcmp(a, "--max-line") || !strcmp(a, "--cache") || !strcmp(a, "--space") ||
                   !strcmp(a, "--load-timeout-ms") || !strcmp(a, "--user") ||
                   !strcmp(a, "--nice")) {
            fprintf(stderr, "meshtune-worker-%s: %s needs a valid value\n", adapter_ops.name, a);
            return 2;
        } else {
            rest[rest_argc++] = argv[i];
        }
    }
    batch_pending = batch_process_enter(batch, batch_nice);
    signal(SIGPIPE, SIG_IGN);
    /* Whatever the worker inherited beyond stdio (a launcher's or a test harness's descriptors)
     * goes no further: its geometry processes and meshers get only what it hands them. */
    if (fork_guard_cloexec_from(3) != 0) {
        worker_log("cannot mark inherited descriptors close-on-exec: %s", strerror(errno));
        return 2;
    }
    if (worker_claim_stdio(&w) != 0) {
        worker_log("cannot set up the protocol channel: %s", strerror(errno));
        return 2;
    }
    w.adapter_argc = rest_argc < GEOMETRY_ARGV_MAX ? rest_argc : GEOMETRY_ARGV_MAX;
    w.adapter_argv = rest;
    if (adapter_ops.init && adapter_ops.init(rest_argc, rest, err, sizeof err) != 0) {
        worker_log("%s", err);
        return 2;
    } else if (!adapter_ops.init && rest_argc > 1) {
        worker_log("unknown argument %s", rest[1]);
        usage();
        return 2;
    }
    size_t n = 0;
    const struct adapter_param *sp = adapter_ops.space(&n);
    if (space_copy(&w.space, sp, n) != 0) {
        worker_log("out of memory");
        return 2;
    }
    if (space_overrides) {
        json_error_t je;
        json_t *o = json_loads(space_overrides, 0, &je);
        if (!o) {
            worker_log("--space: %s", je.text);
            return 2;
        }
        int rc = space_apply_overrides(&w.space, o, err, sizeof err);
        json_decref(o);
        if (rc) {
            worker_log("--space: %s", err);
            return 2;
        }
    }
    const char *tmp = getenv("TMPDIR");
    snprintf(w.scratch, sizeof w.scratch, "%s/meshtune-worker-XXXXXX", tmp && *tmp ? tmp : "/tmp");
    if (!mkdtemp(w.scratch)) {
        worker_log("cannot create a scratch folder in %s: %s", tmp && *tmp ? tmp : "/tmp",
              strerror(errno));
        return 2;
    }
    /* As root the geometry processes run as another user: they must reach their own folder
     * inside (search only: they cannot list the others). */
    if (geteuid() == 0 && !sandbox_disabled && chmod(w.scratch, 0711) != 0) {
        worker_log("cannot open the scratch folder %s to the sandbox's user: %s", w.scratch,
              strerror(errno));
        rmdir(w.scratch);
        return 2;
    }
    w.cache = calloc(w.cache_max, sizeof *w.cache);
    char *line = malloc(w.max_line + 1);
    if (!w.cache || !line) {
        worker_log("out of memory");
        worker_scratch_remove(&w);
        return 2;
    }
    for (;;) {
        /* While this worker waits for its next request (or meshes it, with the request in
         * flight in the pipe): the next geometry's process starts ahead. */
        zygote_spare_start(&w);
        ssize_t len = read_line(&w, line);
        if (len == -1)
            break;
        json_t *answer;
        if (len == -2) {
            char reason[128];
            snprintf(reason, sizeof reason, "bad request: line longer than %zu bytes", w.max_line);
            answer = worker_failed(NULL, reason);
        } else if (len == 0) {
            continue;
        } else {
            if (batch_pending) /* the kernel's limit on autogroup changes has passed by now */
                batch_pending = batch_session_retry(batch_nice);
            answer = worker_handle_line(&w, line, (size_t)len);
        }
        if (!answer)
            answer = worker_failed(NULL, "worker out of memory");
        worker_send(&w, answer);
        json_decref(answer);
    }
    worker_scratch_remove(&w);
    space_free(&w.space);
    free(w.cache);
    free(line);
    free(rest);
    return 0;
}
