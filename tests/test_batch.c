/* tests/test_batch.c: util/batch.c puts the calling thread under SCHED_BATCH. */
#define _GNU_SOURCE /* SCHED_BATCH */
#include <pthread.h>
#include <sched.h>

#include <criterion/criterion.h>

#include "../util/batch.h"

static int policy(void)
{
    struct sched_param sp;
    int p;
    cr_assert_eq(pthread_getschedparam(pthread_self(), &p, &sp), 0);
    return p;
}

Test(batch, the_calling_thread_becomes_batch_work)
{
    cr_assert_eq(policy(), SCHED_OTHER);
    batch_thread_enter();
    cr_expect_eq(policy(), SCHED_BATCH);
    batch_thread_enter(); /* again: it stays */
    cr_expect_eq(policy(), SCHED_BATCH);
}
