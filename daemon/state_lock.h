/* state_lock.h: one meshtuned per state directory. Two daemons on the same directory would both
 * resume and run the same jobs and write the same mesh files; an exclusive lock on a file in the
 * directory, taken before the store is opened, makes the second one stop at once.
 *
 * The lock is flock(2) on STATE_DIR/meshtuned.lock, which also holds the holder's pid (for the
 * message only: the lock, not the pid, decides). The kernel drops it when the process dies, so
 * a crashed daemon never leaves a stale lock behind.
 */
#ifndef DAEMON_STATE_LOCK_H
#define DAEMON_STATE_LOCK_H

#include <stddef.h>

#define STATE_LOCK_FILE "meshtuned.lock"

#define STATE_LOCK_EBUSY (-1) /* another process holds the lock (the message names its pid) */
#define STATE_LOCK_EIO (-2)   /* the directory or the lock file cannot be created or opened */

/* Creates `dir` if missing (mode 0700, parents too), takes the lock and writes this process's
 * pid into the lock file. On success *fd is the lock's descriptor (close-on-exec, so workers
 * do not inherit it): keep it open for as long as the directory is in use; closing it (or
 * exiting) releases the lock. On failure writes a message naming `dir` into err. */
int state_lock_take(const char *dir, int *fd, char *err, size_t errlen);

/* Creates `path` and its missing parents (mode 0700), as `mkdir -p`: the state directory and
 * the folders below it. Returns 0 or a negative errno. */
int state_mkdir_p(const char *path);

#endif
