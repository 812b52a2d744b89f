/* test_eval_cause.c: daemon/eval_cause.c — which failures may be cached, and geometry failures
 * rewritten to name the user's file. Table-driven: worker answers and reasons as the workers
 * write them (adapters/worker.c, mesh/msh_write.c, daemon/pool.c). */
#include <criterion/criterion.h>
#include <string.h>

#include "../daemon/eval_cause.h"

struct cause_case {
    const char *answer; /* JSON of the worker's answer, NULL for no answer */
    const char *reason;
    enum eval_cause want;
};

static const struct cause_case cause_cases[] = {
    /* the agreed "cause" decides */
    {"{\"status\":\"failed\",\"cause\":\"parameters\"}", "mesher crashed: SIGSEGV",
     EVAL_CAUSE_PARAMETERS},
    {"{\"status\":\"failed\",\"cause\":\"geometry\"}", "x.geo: syntax error", EVAL_CAUSE_GEOMETRY},
    {"{\"status\":\"failed\",\"cause\":\"environment\"}", "timeout after 2 s (cpu 10 ms)",
     EVAL_CAUSE_ENVIRONMENT},
    /* a cause we cannot read is never cached */
    {"{\"status\":\"failed\",\"cause\":\"cosmic rays\"}", "whatever", EVAL_CAUSE_ENVIRONMENT},
    {"{\"status\":\"failed\",\"cause\":7}", "whatever", EVAL_CAUSE_ENVIRONMENT},
    /* no answer at all: the worker died under it, the pool closed */
    {NULL, "worker died: SIGKILL", EVAL_CAUSE_ENVIRONMENT},
    /* an older worker: parameters, unless the reason shows an accident */
    {"{\"status\":\"failed\"}", "mesher crashed: SIGSEGV", EVAL_CAUSE_PARAMETERS},
    {"{\"status\":\"failed\"}", "timeout after 30 s", EVAL_CAUSE_PARAMETERS},
    {"{\"status\":\"failed\"}", "memory limit exceeded (512 MiB): mesher crashed: SIGKILL",
     EVAL_CAUSE_PARAMETERS},
    {"{\"status\":\"failed\"}",
     "cannot write the mesh: /s/meshes/job1-s1-0.msh: write failed: No space left on device",
     EVAL_CAUSE_ENVIRONMENT},
    {"{\"status\":\"failed\"}", "mesher crashed: SIGKILL", EVAL_CAUSE_ENVIRONMENT},
    {"{\"status\":\"failed\"}", "mesher crashed: SIGTERM", EVAL_CAUSE_ENVIRONMENT},
    {"{\"status\":\"failed\"}", "worker cannot fork the evaluation", EVAL_CAUSE_ENVIRONMENT},
    {"{\"status\":\"failed\"}", "the worker is shutting down", EVAL_CAUSE_ENVIRONMENT},
    /* an external mesher's own error mentioning a signal by number stays the parameters' */
    {"{\"status\":\"failed\"}", "mesher crashed: signal 31", EVAL_CAUSE_PARAMETERS},
};

Test(eval_cause, causes_read_from_answers_and_old_reasons)
{
    for (size_t i = 0; i < sizeof cause_cases / sizeof cause_cases[0]; i++) {
        const struct cause_case *c = &cause_cases[i];
        json_t *a = c->answer ? json_loads(c->answer, 0, NULL) : NULL;
        cr_assert(!c->answer || a, "case %zu: bad JSON", i);
        cr_expect_eq(eval_cause_of(a, c->reason), c->want, "case %zu (%s): got %s, want %s", i,
                     c->reason, eval_cause_name(eval_cause_of(a, c->reason)),
                     eval_cause_name(c->want));
        json_decref(a);
    }
}

Test(eval_cause, disk_full_is_told_apart)
{
    cr_expect(eval_reason_disk_full("x: write failed: No space left on device"));
    cr_expect(eval_reason_disk_full("x: write failed: Disk quota exceeded"));
    cr_expect(!eval_reason_disk_full("x: write failed: Input/output error"));
    cr_expect(!eval_reason_disk_full(NULL));
    cr_expect(!eval_reason_environmental(NULL));
}

Test(eval_cause, a_worker_that_stopped_answering_is_told_from_a_slurm_step_that_never_ran)
{
    cr_expect(eval_reason_worker_hang("timeout after 30 s"));
    cr_expect(!eval_reason_worker_hang("timeout after 30 s; srun: Partition in DOWN state"));
    cr_expect(!eval_reason_worker_hang("worker died: SIGKILL"));
    cr_expect(!eval_reason_worker_hang(NULL));
}

#define HASH "5f3c00112233445566778899aabbccddeeff00112233445566778899aabbccdd"

struct rename_case {
    const char *reason, *want;
};

static const struct rename_case rename_cases[] = {
    /* the worker's load error: the daemon's copy, then Gmsh's message about the worker's */
    {"/var/lib/meshtuned/geometries/" HASH ".geo: Gmsh cannot read it: "
     "'/tmp/meshtune-worker-wbtsrd/g1.geo', line 1: syntax error (;)",
     "/home/u/wing.geo: Gmsh cannot read it: '/home/u/wing.geo', line 1: syntax error (;)"},
    /* a shipped copy in the scratch folder */
    {"cannot load /tmp/x/shipped-" HASH ".step, giving up",
     "cannot load /home/u/wing.geo, giving up"},
    /* nothing internal: unchanged */
    {"Gmsh cannot read it: line 3: unknown command", "Gmsh cannot read it: line 3: unknown command"},
    {"", ""},
};

Test(eval_cause, geometry_failures_name_the_users_file)
{
    for (size_t i = 0; i < sizeof rename_cases / sizeof rename_cases[0]; i++) {
        char out[512];
        eval_reason_rename(rename_cases[i].reason, HASH, "/home/u/wing.geo", out, sizeof out);
        cr_expect_str_eq(out, rename_cases[i].want, "case %zu", i);
    }
}

Test(eval_cause, rename_never_overflows)
{
    char out[16];
    eval_reason_rename("/s/geometries/" HASH ".geo: error", HASH, "/a/very/long/user/name.geo",
                       out, sizeof out);
    cr_expect_eq(strlen(out), sizeof out - 1);
    cr_expect_eq(strncmp(out, "/a/very/long/us", 15), 0, "%s", out);
}
