/* tests/test_batch.c: util/batch.c puts the calling thread, or the calling process and its
 * children, under SCHED_BATCH (a process also nicer, a session's autogroup too). */
#define _GNU_SOURCE /* SCHED_BATCH */
#include <errno.h>
#include <pthread.h>
#include <sched.h>
#include <stdio.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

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

static int nice_now(void)
{
    errno = 0;
    int n = getpriority(PRIO_PROCESS, 0);
    cr_assert_eq(errno, 0);
    return n;
}

/* The autogroup's nice from /proc/self/autogroup ("/autogroup-N nice K"), or -100 when the
 * kernel has no autogroups. */
static int autogroup_nice(void)
{
    FILE *f = fopen("/proc/self/autogroup", "r");
    int n = -100;
    if (!f)
        return n;
    if (fscanf(f, "%*s nice %d", &n) != 1)
        n = -100;
    fclose(f);
    return n;
}

/* sched_getscheduler, not pthread_getschedparam: glibc keeps what the latter read first. */
Test(batch, a_process_and_its_children_become_batch_work)
{
    int before = nice_now(), want = before + 7 > 19 ? 19 : before + 7;
    cr_assert_eq(sched_getscheduler(0), SCHED_OTHER);
    cr_expect_eq(batch_process_enter(BATCH_POLICY_BATCH, 7), 0); /* not a session leader: no autogroup */
    cr_expect_eq(sched_getscheduler(0), SCHED_BATCH);
    cr_expect_eq(nice_now(), want);
    pid_t pid = fork();
    cr_assert_geq(pid, 0);
    if (pid == 0) /* a child inherits both */
        _exit(sched_getscheduler(0) == SCHED_BATCH && nice_now() == want ? 0 : 1);
    int status;
    cr_assert_eq(waitpid(pid, &status, 0), pid);
    cr_expect(WIFEXITED(status) && WEXITSTATUS(status) == 0, "the child is not batch work");
}

Test(batch, a_session_leaders_autogroup_is_reniced_and_no_one_elses)
{
    int mine = autogroup_nice();
    if (mine == -100)
        cr_skip_test("no autogroups in this kernel");
    int fds[2];
    cr_assert_eq(pipe(fds), 0);
    pid_t pid = fork();
    cr_assert_geq(pid, 0);
    if (pid == 0) {
        /* A session of its own, as the daemon starts a worker; the kernel may ask it to
         * retry (one change per 0.1 s unless privileged). */
        int rc = setsid() < 0 ? -1 : batch_process_enter(BATCH_POLICY_NONE, 5);
        for (int i = 0; rc == 1 && i < 50; i++) {
            usleep(20000);
            rc = batch_session_retry(5);
        }
        int n = autogroup_nice();
        _exit(write(fds[1], &n, sizeof n) == sizeof n && rc == 0 ? 0 : 1);
    }
    int n = -1, status;
    cr_assert_eq(read(fds[0], &n, sizeof n), (ssize_t)sizeof n);
    cr_assert_eq(waitpid(pid, &status, 0), pid);
    cr_expect(WIFEXITED(status) && WEXITSTATUS(status) == 0);
    cr_expect_eq(n, 5, "the new session's autogroup is at nice %d", n);
    cr_expect_eq(autogroup_nice(), mine, "the caller's own session was reniced");
}

Test(batch, the_policy_alone_leaves_nice_and_autogroup_as_they_were)
{
    int before = nice_now(), ag = autogroup_nice();
    pid_t pid = fork();
    cr_assert_geq(pid, 0);
    if (pid == 0) {
        int ok = setsid() >= 0 && batch_process_enter(BATCH_POLICY_BATCH, 0) == 0;
        _exit(ok && sched_getscheduler(0) == SCHED_BATCH && nice_now() == before &&
                      autogroup_nice() == (ag == -100 ? -100 : 0)
                  ? 0
                  : 1);
    }
    int status;
    cr_assert_eq(waitpid(pid, &status, 0), pid);
    cr_expect(WIFEXITED(status) && WEXITSTATUS(status) == 0);
    cr_expect_eq(sched_getscheduler(0), SCHED_OTHER, "the caller changed");
}

Test(batch, the_idle_policy)
{
    int before = nice_now();
    cr_expect_eq(batch_process_enter(BATCH_POLICY_IDLE, 0), 0);
    cr_expect_eq(sched_getscheduler(0), SCHED_IDLE);
    cr_expect_eq(nice_now(), before);
}
