/* batch.c: see batch.h. */
#define _GNU_SOURCE /* SCHED_BATCH */
#include "batch.h"

#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <sched.h>
#include <stdio.h>
#include <sys/resource.h>
#include <unistd.h>

void batch_thread_enter(void)
{
    /* SCHED_BATCH: the thread is "mildly disfavored in scheduling decisions" on wakeup, so a
     * waking worker does not push the loop that woke it off its core. Non-real-time: no
     * privilege needed. */
    static _Thread_local int entered;
    struct sched_param sp = {0};
    if (entered)
        return;
    entered = 1;
    (void)pthread_setschedparam(pthread_self(), SCHED_BATCH, &sp);
}

int batch_session_retry(int nice)
{
    char s[16];
    int n = snprintf(s, sizeof s, "%d\n", nice > 19 ? 19 : nice), rc = 0;
    /* Only a session leader's autogroup is its own: another's would renice a terminal's or
     * a launcher's whole session. */
    if (getsid(0) != getpid())
        return 0;
    int fd = open("/proc/self/autogroup", O_WRONLY | O_CLOEXEC);
    if (fd < 0)
        return 0; /* no autogroups in this kernel: the process's own nice is what counts */
    if (write(fd, s, (size_t)n) < 0 && errno == EAGAIN)
        rc = 1;
    close(fd);
    return rc;
}

int batch_process_enter(int batch, int nice)
{
    struct sched_param sp = {0};
    /* The policy keeps the nice value; both pass to children through fork and exec. */
    if (batch != BATCH_POLICY_NONE)
        (void)sched_setscheduler(0, batch == BATCH_POLICY_IDLE ? SCHED_IDLE : SCHED_BATCH, &sp);
    if (nice <= 0)
        return 0;
    errno = 0;
    int now = getpriority(PRIO_PROCESS, 0);
    if (errno == 0) {
        int to = now + nice;
        (void)setpriority(PRIO_PROCESS, 0, to > 19 ? 19 : to);
    }
    return batch_session_retry(nice);
}
