/* batch.h: marking a thread's work as batch work for the kernel's scheduler, so that a thread
 * pool's computation (breeding a generation) never preempts an event loop on a machine with no
 * idle core. Not a thread pool itself: libuv's is used.
 */
#ifndef UTIL_BATCH_H
#define UTIL_BATCH_H

/* Puts the calling thread under SCHED_BATCH, the first time it is called on that thread (later
 * calls cost a thread-local read). A policy the system refuses is left as it was: the work
 * runs the same, only with the default wakeup behaviour. */
void batch_thread_enter(void);

#endif
