/* batch.h: marking work as batch work for the kernel's scheduler, so that computation (a thread
 * pool breeding a generation, a mesher worker and every process it starts) never keeps an event
 * loop off a CPU on a machine with no idle core. Not a thread pool itself: libuv's is used.
 */
#ifndef UTIL_BATCH_H
#define UTIL_BATCH_H

/* Puts the calling thread under SCHED_BATCH, the first time it is called on that thread (later
 * calls cost a thread-local read). A policy the system refuses is left as it was: the work
 * runs the same, only with the default wakeup behaviour. */
void batch_thread_enter(void);

/* Makes the calling process, and every process it forks or execs from then on, batch work.
 * `batch` BATCH_POLICY_BATCH: SCHED_BATCH, so that its wakeups never preempt another process;
 * BATCH_POLICY_IDLE: SCHED_IDLE, so that any other process waking on its CPU preempts it too
 * (either way its share of the CPUs against other sessions is unchanged); 0: the policy as it
 * was. `nice` > 0: also `nice` steps nicer than it was (capped at
 * 19) and, when the caller leads its own session, that session's autogroup at nice `nice`: with
 * autogroups (sched(7)) the kernel shares the CPUs between sessions first, so a process's own
 * nice only weighs against its session's other processes, while the autogroup's weighs against
 * every other session on the machine. Call it while the process has one thread. Returns 0 when
 * everything was applied or cannot be (no autogroups, a policy refused: the work runs the same,
 * at its old priority), or 1 when the kernel asked to wait before the autogroup's nice changes
 * (it allows unprivileged callers one change per 0.1 s): call batch_session_retry later. */
enum { BATCH_POLICY_NONE, BATCH_POLICY_BATCH, BATCH_POLICY_IDLE };
int batch_process_enter(int batch, int nice);

/* Sets the session's autogroup nice that batch_process_enter could not set yet; the same
 * returns. */
int batch_session_retry(int nice);

#endif
