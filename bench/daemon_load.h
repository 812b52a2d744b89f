/* daemon_load.h: bench_daemon's load generator: LOAD_CONNS connections on one libuv loop
 * asking a daemon one method while another part of the benchmark watches its CPU; a closed
 * loop (the most it answers per second) or an open loop at a fixed rate (the latency at that
 * rate), daemon_load.c says why both. Not a library: bench_daemon's and nothing else's. */
#ifndef BENCH_DAEMON_LOAD_H
#define BENCH_DAEMON_LOAD_H

#include <stddef.h>
#include <sys/types.h>

#include <jansson.h>

#define LOAD_CONNS 100

struct load_result {
    double rps, p50_ms, p99_ms, max_ms;
    size_t requests, errors;
    double daemon_cpu_s, bench_cpu_s, window_s;
    double daemon_wait_s; /* the daemon's loop runnable, waiting for a CPU */
    /* open loop only */
    double rate;            /* the schedule's requests/s */
    double sent_rps;        /* the rate the measured requests went out at */
    double late_p50_ms, late_p99_ms, late_max_ms; /* send time - due time, every request */
    double gen_late_p99_ms; /* the same for requests whose connection was free when due */
    size_t held;            /* requests due while their connection still waited */
};

/* Connection i asks `method` about jobs[i % njobs] ({"job": id}; njobs 0: no params) of the
 * daemon on 127.0.0.1:port for `seconds` after a warm-up: in a closed loop (rate 0), or at
 * `rate` requests/s in an open one. `daemon`: the process whose CPU and waits are counted. */
void load_run(int port, pid_t daemon, const char *method, const json_int_t *jobs,
              size_t njobs, double seconds, double rate, struct load_result *out);

/* CPU time (user + system) a process has used so far, from /proc/PID/stat; 0 if unreadable. */
double load_cpu_seconds(pid_t pid);

/* Provided by the program: says what failed and exits (bench_daemon stops its daemon first). */
void bench_die(const char *fmt, ...) __attribute__((format(printf, 1, 2), noreturn));

#endif
