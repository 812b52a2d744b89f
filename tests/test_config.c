/* test_config.c: daemon/config.c's rule for how the workers run (policy, nice, sessions) from
 * the daemon's session and its options, and the options that set them. */
#include <criterion/criterion.h>
#include <string.h>

#include "../daemon/config.h"

struct workers {
    int policy, nice, own_sessions;
};

static struct workers workers_of(const struct daemon_config *c, int leads_session, int launched)
{
    struct workers w;
    daemon_config_workers(c, leads_session, launched, &w.policy, &w.nice, &w.own_sessions);
    return w;
}

static int args(struct daemon_config *c, const char *a, const char *b)
{
    char err[256];
    char *argv[] = {"meshtuned", (char *)a, (char *)b, NULL};
    return daemon_config_args(c, 3, argv, err, sizeof err);
}

Test(config, a_daemon_leading_its_session_keeps_batch_workers_at_nice_19_in_it)
{
    struct daemon_config c;
    daemon_config_init(&c);
    struct workers w = workers_of(&c, 1, 0);
    cr_expect_eq(w.policy, BATCH_POLICY_BATCH);
    cr_expect_eq(w.nice, 19);
    cr_expect_eq(w.own_sessions, 0);
    daemon_config_free(&c);
}

Test(config, a_daemon_sharing_its_session_starts_normal_workers_in_sessions_of_their_own)
{
    struct daemon_config c;
    daemon_config_init(&c);
    struct workers w = workers_of(&c, 0, 0);
    cr_expect_eq(w.policy, BATCH_POLICY_NONE);
    cr_expect_eq(w.nice, 0);
    cr_expect_eq(w.own_sessions, 1);
    daemon_config_free(&c);
}

Test(config, launched_workers_get_no_nice_unless_asked)
{
    struct daemon_config c;
    daemon_config_init(&c);
    /* A launcher's step leads a session of its own: a nice there would renice that session. */
    struct workers w = workers_of(&c, 1, 1);
    cr_expect_eq(w.policy, BATCH_POLICY_BATCH);
    cr_expect_eq(w.nice, 0);
    cr_assert_eq(args(&c, "--worker-nice", "7"), 0);
    cr_expect_eq(workers_of(&c, 1, 1).nice, 7);
    daemon_config_free(&c);
}

Test(config, a_policy_given_alone_runs_at_the_daemons_nice)
{
    struct daemon_config c;
    daemon_config_init(&c);
    cr_assert_eq(args(&c, "--worker-policy", "idle"), 0);
    struct workers w = workers_of(&c, 1, 0);
    cr_expect_eq(w.policy, BATCH_POLICY_IDLE);
    cr_expect_eq(w.nice, 0);
    cr_expect_eq(w.own_sessions, 0);
    cr_expect_eq(workers_of(&c, 0, 0).policy, BATCH_POLICY_IDLE);
    daemon_config_free(&c);
}

Test(config, a_nice_given_alone_keeps_the_sessions_policy)
{
    struct daemon_config c;
    daemon_config_init(&c);
    cr_assert_eq(args(&c, "--worker-nice", "0"), 0);
    cr_expect_eq(workers_of(&c, 1, 0).policy, BATCH_POLICY_BATCH);
    cr_expect_eq(workers_of(&c, 1, 0).nice, 0);
    cr_expect_eq(workers_of(&c, 0, 0).policy, BATCH_POLICY_NONE);
    cr_assert_eq(args(&c, "--worker-nice", "5"), 0);
    cr_expect_eq(workers_of(&c, 0, 0).nice, 5);
    daemon_config_free(&c);
}

Test(config, a_bad_worker_nice_is_refused_by_name)
{
    struct daemon_config c;
    char err[256];
    char *argv[] = {"meshtuned", "--worker-nice", "20", NULL};
    daemon_config_init(&c);
    cr_expect_eq(daemon_config_args(&c, 3, argv, err, sizeof err), -1);
    cr_expect(strstr(err, "--worker-nice") != NULL, "%s", err);
    cr_expect_eq(workers_of(&c, 1, 0).nice, 19, "a refused value changes nothing");
    daemon_config_free(&c);
}
