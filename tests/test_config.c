/* test_config.c: daemon/config.c's rule for how the workers run (policy, CPUs, sessions) from
 * the daemon's session and its options, and the options that set them. */
#include <criterion/criterion.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../daemon/config.h"

struct workers {
    int policy, spread, own_sessions;
};

static struct workers workers_of(const struct daemon_config *c, int leads_session, int launched)
{
    struct workers w;
    daemon_config_workers(c, leads_session, launched, &w.policy, &w.spread, &w.own_sessions);
    return w;
}

static int args(struct daemon_config *c, const char *a, const char *b)
{
    char err[256];
    char *argv[] = {"meshtuned", (char *)a, (char *)b, NULL};
    return daemon_config_args(c, 3, argv, err, sizeof err);
}

Test(config, a_daemon_leading_its_session_keeps_idle_workers_in_it_on_cpus_of_their_own)
{
    struct daemon_config c;
    daemon_config_init(&c);
    struct workers w = workers_of(&c, 1, 0);
    cr_expect_eq(w.policy, BATCH_POLICY_IDLE);
    cr_expect_eq(w.spread, 1);
    cr_expect_eq(w.own_sessions, 0);
    daemon_config_free(&c);
}

Test(config, a_daemon_sharing_its_session_starts_normal_unpinned_workers_in_sessions_of_their_own)
{
    struct daemon_config c;
    daemon_config_init(&c);
    struct workers w = workers_of(&c, 0, 0);
    cr_expect_eq(w.policy, BATCH_POLICY_NONE);
    cr_expect_eq(w.spread, 0);
    cr_expect_eq(w.own_sessions, 1);
    daemon_config_free(&c);
}

Test(config, launched_workers_are_never_pinned)
{
    struct daemon_config c;
    daemon_config_init(&c);
    /* A launcher's step runs on CPUs that are not the daemon's. */
    cr_expect_eq(workers_of(&c, 1, 1).spread, 0);
    cr_assert_eq(args(&c, "--worker-affinity", "spread"), 0);
    cr_expect_eq(workers_of(&c, 1, 1).spread, 0);
    cr_expect_eq(workers_of(&c, 0, 0).spread, 1);
    daemon_config_free(&c);
}

Test(config, the_options_override_the_sessions_rule)
{
    struct daemon_config c;
    daemon_config_init(&c);
    cr_assert_eq(args(&c, "--worker-policy", "batch"), 0);
    cr_assert_eq(args(&c, "--worker-affinity", "none"), 0);
    struct workers w = workers_of(&c, 1, 0);
    cr_expect_eq(w.policy, BATCH_POLICY_BATCH);
    cr_expect_eq(w.spread, 0);
    cr_expect_eq(w.own_sessions, 0);
    cr_expect_eq(workers_of(&c, 0, 0).policy, BATCH_POLICY_BATCH);
    daemon_config_free(&c);
}

Test(config, a_bad_worker_affinity_is_refused_by_name_and_changes_nothing)
{
    struct daemon_config c;
    char err[256];
    char *argv[] = {"meshtuned", "--worker-affinity", "all", NULL};
    daemon_config_init(&c);
    cr_expect_eq(daemon_config_args(&c, 3, argv, err, sizeof err), -1);
    cr_expect(strstr(err, "--worker-affinity") != NULL && strstr(err, "all") != NULL, "%s", err);
    cr_expect_eq(workers_of(&c, 1, 0).spread, 1);
    daemon_config_free(&c);
}

Test(config, worker_affinity_in_the_config_file)
{
    struct daemon_config c;
    char err[512], path[] = "/tmp/meshtune-test-config-XXXXXX";
    int fd = mkstemp(path);
    cr_assert_geq(fd, 0);
    cr_assert_eq(write(fd, "{\"worker_affinity\": \"none\"}", 27), 27);
    close(fd);
    daemon_config_init(&c);
    cr_expect_eq(daemon_config_load(&c, path, err, sizeof err), 0, "%s", err);
    cr_expect_eq(workers_of(&c, 1, 0).spread, 0);
    fd = open(path, O_WRONLY | O_TRUNC);
    cr_assert_geq(fd, 0);
    cr_assert_eq(write(fd, "{\"worker_affinity\": 3}", 22), 22);
    close(fd);
    cr_expect_eq(daemon_config_load(&c, path, err, sizeof err), -1);
    cr_expect(strstr(err, "worker_affinity") != NULL, "%s", err);
    unlink(path);
    daemon_config_free(&c);
}
