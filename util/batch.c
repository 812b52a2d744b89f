/* batch.c: see batch.h. */
#define _GNU_SOURCE /* SCHED_BATCH */
#include "batch.h"

#include <pthread.h>
#include <sched.h>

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
