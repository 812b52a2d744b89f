/* state_lock.c: the state directory's lock file (state_lock.h). Not a general lock library:
 * one exclusive, non-blocking lock, held for the life of the process. */
#include "state_lock.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

int state_mkdir_p(const char *path)
{
    char buf[4096];
    size_t i, n = strlen(path);
    if (n == 0 || n >= sizeof buf)
        return -ENAMETOOLONG;
    memcpy(buf, path, n + 1);
    for (i = 1; i <= n; i++)
        if (buf[i] == '/' || buf[i] == '\0') {
            char c = buf[i];
            buf[i] = '\0';
            if (mkdir(buf, 0700) != 0 && errno != EEXIST)
                return -errno;
            buf[i] = c;
        }
    return 0;
}

/* The pid the holder wrote, or 0 if the file does not hold one (yet: the holder may be between
 * flock and write). */
static long holder_pid(int fd)
{
    char buf[32];
    ssize_t n = pread(fd, buf, sizeof buf - 1, 0);
    char *end;
    long pid;
    if (n <= 0)
        return 0;
    buf[n] = '\0';
    pid = strtol(buf, &end, 10);
    return end != buf && pid > 0 ? pid : 0;
}

int state_lock_take(const char *dir, int *fd, char *err, size_t errlen)
{
    char path[4200], pid[32];
    int rc, lfd;
    size_t n;

    *fd = -1;
    if ((rc = state_mkdir_p(dir)) < 0) {
        snprintf(err, errlen, "state directory %s: cannot create: %s", dir, strerror(-rc));
        return STATE_LOCK_EIO;
    }
    snprintf(path, sizeof path, "%s/%s", dir, STATE_LOCK_FILE);
    /* No O_TRUNC: the file may be another daemon's, whose pid we are about to report. */
    lfd = open(path, O_RDWR | O_CREAT | O_CLOEXEC, 0600);
    if (lfd < 0) {
        snprintf(err, errlen, "state directory %s: cannot open its lock file %s: %s", dir,
                 STATE_LOCK_FILE, strerror(errno));
        return STATE_LOCK_EIO;
    }
    if (flock(lfd, LOCK_EX | LOCK_NB) != 0) {
        int e = errno;
        if (e == EWOULDBLOCK) {
            long holder = holder_pid(lfd);
            if (holder)
                snprintf(err, errlen, "state directory %s is in use by another meshtuned "
                         "(pid %ld, lock file %s)", dir, holder, STATE_LOCK_FILE);
            else
                snprintf(err, errlen, "state directory %s is in use by another meshtuned "
                         "(lock file %s)", dir, STATE_LOCK_FILE);
        } else {
            snprintf(err, errlen, "state directory %s: cannot lock %s: %s", dir,
                     STATE_LOCK_FILE, strerror(e));
        }
        close(lfd);
        return e == EWOULDBLOCK ? STATE_LOCK_EBUSY : STATE_LOCK_EIO;
    }
    /* Ours now: replace whatever pid an earlier (dead) holder left. A failure to write it only
     * costs the pid in a competitor's message, not the lock. */
    n = (size_t)snprintf(pid, sizeof pid, "%ld\n", (long)getpid());
    if (ftruncate(lfd, 0) != 0 || pwrite(lfd, pid, n, 0) != (ssize_t)n)
        fprintf(stderr, "meshtuned: cannot write the pid into %s: %s\n", path, strerror(errno));
    *fd = lfd;
    return 0;
}
