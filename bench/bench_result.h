/* bench_result.h: the one line each benchmark prints per measured target, which
 * scripts/run-bench gathers into the closing table of `make bench`:
 *
 *     RESULT<TAB>name<TAB>value<TAB>target<TAB>met|missed|info
 *
 * `value` and `target` are free text with their units ("26.3 ms", "<= 10 %"); "info" marks a
 * figure printed for context (a machine ceiling, a load average) that has no target. */
#ifndef BENCH_BENCH_RESULT_H
#define BENCH_BENCH_RESULT_H

#include <stdarg.h>
#include <stdio.h>

enum bench_verdict { BENCH_MISSED = 0, BENCH_MET = 1, BENCH_INFO = 2 };

static inline void bench_result(const char *name, const char *target, enum bench_verdict v,
                                const char *value_fmt, ...)
    __attribute__((format(printf, 4, 5)));

static inline void bench_result(const char *name, const char *target, enum bench_verdict v,
                                const char *value_fmt, ...)
{
    va_list ap;
    printf("RESULT\t%s\t", name);
    va_start(ap, value_fmt);
    vprintf(value_fmt, ap);
    va_end(ap);
    printf("\t%s\t%s\n", target ? target : "-",
           v == BENCH_INFO ? "info" : v == BENCH_MET ? "met" : "missed");
    fflush(stdout);
}

#endif
