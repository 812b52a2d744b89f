/* worker_prefault.c: the pages an evaluation touches, learned from the evaluations themselves
 * and made present by the next evaluation child while it waits for its request (worker_zygote.c,
 * "the evaluation child forked ahead").
 *
 * Why: what a forked evaluation pays over the same meshing in-process is the first access of
 * each page in its new address space. Measured on the paravirtualized VM the benchmarks ran on:
 * a page fault costs 10-16 µs of the guest's CPU and 30-45 µs of wall time, a copy-on-write one
 * about 13 µs of CPU, and even a page already mapped costs 1-5 µs at its first access; an
 * evaluation of the bundled fillet took about 380 faults. A child that makes those pages
 * present and touches them while parked takes that time off the request's path (1 fault left).
 *
 * Which pages: a learning child (the first evaluations of a geometry, then one in LEARN_EVERY)
 * is parked without touching anything, and after its answer is written reads its own
 * /proc/self/pagemap over the zygote's mappings: a present file page was read (fork copies no
 * page-table entries of a file mapping without private copies); a present private page mapped
 * by this process alone was written (copied at the first write, or a heap page it allocated).
 * The zygote keeps what the last WINDOW reports saw, in static arrays (it allocates nothing
 * after its load). A page its table does not cover is left to its fault.
 *
 * The heap: right after the load the zygote makes the allocator keep everything in one heap
 * that is never trimmed and extends it by HEAP_RESERVE bytes it never touches (address space
 * only). An evaluation's allocations then land on pages of the zygote's own mappings, which
 * are learned and copied ahead like any other, instead of on pages the kernel maps afresh at
 * each evaluation (the heap's growth, glibc's mappings for blocks of 128 KiB and more).
 *
 * Same request, same mesh: the allocator's settings and the reserve are set once, before the
 * first fork, so every evaluation child starts from the same state; what a parked child does
 * changes no byte the mesher can read (reads, copies of unchanged contents) and no address it
 * is given, so the meshes cannot depend on what was learned or touched.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <malloc.h>
#include <poll.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <unistd.h>

#include "../util/io.h"
#include "worker_int.h"

#ifndef MADV_POPULATE_READ
#define MADV_POPULATE_READ 22 /* Linux 5.14 */
#endif
#ifndef MADV_POPULATE_WRITE
#define MADV_POPULATE_WRITE 23
#endif

#define PAGE 4096u
#define MAPS_MAX 4096
#define PAGES_MAX (1u << 18) /* 1 GiB of mappings covered */
#define CLASS_READ 1          /* a file page an evaluation read */
#define CLASS_WRITE 2         /* a private page it wrote */
/* The first evaluations of a geometry learn, then one in LEARN_EVERY (so that what other
 * parameters touch comes in); a learning evaluation runs without the prefault. */
#define LEARN_FIRST 3
#define LEARN_EVERY 32
/* A page no report saw in the last WINDOW is no longer touched ahead. */
#define WINDOW 4
#define HEAP_RESERVE (64u << 20)
/* While parked, the child looks for its request every so many pages: the prefault is never
 * what a request waits for. */
#define POLL_EVERY 64

struct map {
    uintptr_t lo, hi;
    uint32_t base;        /* its first page's index in the page arrays */
    int private_writable; /* rw-p: a written page can be copied ahead */
};

static struct map maps[MAPS_MAX];
static size_t nmaps;
static uint32_t npages;
static uint8_t classes[PAGES_MAX];  /* what the reports in the window saw */
static uint16_t seen[PAGES_MAX];    /* the last report that saw the page, 0: none */
static uint8_t received[PAGES_MAX]; /* one child's report */
static uint16_t reports;
static unsigned forks;
static char maps_text[1 << 19];
/* The heap before the mesher's initialisation and at the end of the load: until something is
 * learned, a parked child copies it. */
static uintptr_t heap_lo, heap_hi;

void prefault_heap_start(void)
{
    heap_lo = (uintptr_t)sbrk(0);
}

void prefault_heap_reserve(void)
{
    heap_hi = (uintptr_t)sbrk(0);
#ifdef __GLIBC__
    mallopt(M_MMAP_THRESHOLD, 32 << 20); /* glibc's largest */
    mallopt(M_TRIM_THRESHOLD, INT_MAX);
    mallopt(M_TOP_PAD, HEAP_RESERVE);
    /* One block larger than all the heap's free space makes malloc extend it, by the pad
     * (volatile: a compiler may drop a malloc whose block is only freed). */
    void *volatile p = malloc(mallinfo2().fordblks + PAGE);
    free(p);
    mallopt(M_TOP_PAD, 128 << 10); /* glibc's default again */
#endif
}

/* Reads /proc/self/maps into maps_text: 0 or -1. */
static int read_maps(void)
{
    int fd = open("/proc/self/maps", O_RDONLY | O_CLOEXEC);
    if (fd < 0)
        return -1;
    size_t n = 0;
    for (;;) {
        ssize_t k = read(fd, maps_text + n, sizeof maps_text - 1 - n);
        if (k < 0 && errno == EINTR)
            continue;
        if (k <= 0)
            break;
        n += (size_t)k;
    }
    close(fd);
    maps_text[n] = '\0';
    return n > 0 && n < sizeof maps_text - 1 ? 0 : -1;
}

void prefault_init(void)
{
    nmaps = npages = 0;
    if (read_maps() != 0)
        return;
    for (char *line = maps_text; *line && nmaps < MAPS_MAX;) {
        char *nl = strchr(line, '\n');
        if (nl)
            *nl = '\0';
        char *p;
        uintptr_t lo = strtoul(line, &p, 16), hi = strtoul(p + 1, &p, 16);
        const char *perm = p + 1;
        /* Not the kernel's pages: no faults to save. (The stack's mapping only grows: what it
         * covers now stays mapped.) */
        int skip = perm[0] != 'r' || strstr(perm, "[vvar") || strstr(perm, "[vsyscall") ||
                   strstr(perm, "[vdso");
        uint32_t n = (uint32_t)((hi - lo) / PAGE);
        if (!skip && hi > lo && n <= PAGES_MAX - npages) {
            maps[nmaps++] = (struct map){lo, hi, npages, perm[1] == 'w' && perm[3] == 'p'};
            npages += n;
        }
        if (!nl)
            break;
        line = nl + 1;
    }
}

int prefault_learning(void)
{
    unsigned k = forks++;
    return npages && (k < LEARN_FIRST || k % LEARN_EVERY == 0);
}

static int wanted(uint32_t i, uint8_t bit)
{
    return (classes[i] & bit) && seen[i] && (uint16_t)(reports - seen[i]) < WINDOW;
}

/* Whether the request has come (or the pipe ended): the parked child stops touching. */
static int request_waiting(int fd)
{
    struct pollfd p = {.fd = fd, .events = POLLIN};
    return poll(&p, 1, 0) > 0;
}

/* Not instrumented: a byte of any page is read, a sanitizer's poisoned ones too. */
__attribute__((no_sanitize_address)) void prefault_touch(int request_fd)
{
    /* Only advice: a kernel before 5.14 says EINVAL, and a page it cannot populate is left to
     * its fault. */
    uintptr_t lo = heap_lo & ~(uintptr_t)(PAGE - 1), hi = heap_hi;
    if (hi > lo)
        madvise((void *)lo, hi - lo, MADV_POPULATE_WRITE);
    /* The written pages first (a copy-on-write fault costs the most), then the read ones. The
     * table is the zygote's, whose mappings have not changed since (it maps nothing after its
     * load), so every address touched is mapped and readable. */
    volatile unsigned sink = 0;
    unsigned done = 0;
    for (uint8_t bit = CLASS_WRITE; bit; bit = bit == CLASS_WRITE ? CLASS_READ : 0) {
        for (size_t k = 0; k < nmaps; k++) {
            const struct map *m = &maps[k];
            if (bit == CLASS_WRITE && !m->private_writable)
                continue;
            uint32_t n = (uint32_t)((m->hi - m->lo) / PAGE);
            for (uint32_t i = 0; i < n;) {
                if (!wanted(m->base + i, bit)) {
                    i++;
                    continue;
                }
                uint32_t j = i;
                while (j < n && j - i < POLL_EVERY && wanted(m->base + j, bit))
                    j++;
                void *at = (void *)(m->lo + (uintptr_t)i * PAGE);
                madvise(at, (size_t)(j - i) * PAGE,
                        bit == CLASS_WRITE ? MADV_POPULATE_WRITE : MADV_POPULATE_READ);
                /* A page already mapped still costs at its first access: read a byte of each. */
                for (uint32_t t = i; t < j; t++)
                    sink += *(volatile const unsigned char *)(m->lo + (uintptr_t)t * PAGE);
                done += j - i;
                i = j;
                if (done >= POLL_EVERY) {
                    done = 0;
                    if (request_waiting(request_fd))
                        return;
                }
            }
        }
    }
    (void)sink;
}

/* What a learning child writes after its answer: this, then `npages` class bytes. */
struct learned_head {
    uint32_t magic;
    uint32_t npages;
};
#define LEARNED_MAGIC 0x70616765u

void prefault_learn_report(int fd)
{
    /* A process that changed its user (the sandbox's drop from root) is not dumpable, and its
     * /proc files then belong to root: pagemap would refuse it. Dumpable again, for the
     * moment before its exit, once its answer is sent; Landlock keeps the other geometries'
     * processes from tracing it all the same. */
    prctl(PR_SET_DUMPABLE, 1, 0, 0, 0);
    struct learned_head h = {LEARNED_MAGIC, npages};
    int pm = open("/proc/self/pagemap", O_RDONLY | O_CLOEXEC);
    if (pm < 0) {
        h.npages = 0; /* a report all the same: the zygote never waits for one that is not coming */
        io_write_all(fd, &h, sizeof h);
        return;
    }
    uint64_t e[512];
    for (size_t k = 0; k < nmaps; k++) {
        const struct map *m = &maps[k];
        uint32_t n = (uint32_t)((m->hi - m->lo) / PAGE);
        for (uint32_t i = 0; i < n;) {
            uint32_t c = n - i < 512 ? n - i : 512;
            ssize_t got = pread(pm, e, c * sizeof e[0], (off_t)((m->lo / PAGE + i) * sizeof e[0]));
            uint32_t have = got > 0 ? (uint32_t)((size_t)got / sizeof e[0]) : 0;
            for (uint32_t j = 0; j < c; j++) {
                uint64_t v = j < have ? e[j] : 0; /* bits: 63 present, 61 file, 56 exclusive */
                received[m->base + i + j] = !(v >> 63 & 1) ? 0
                                            : v >> 61 & 1  ? CLASS_READ
                                            : v >> 56 & 1  ? CLASS_WRITE
                                                           : 0;
            }
            i += c;
        }
    }
    close(pm);
    if (io_write_all(fd, &h, sizeof h) == 0)
        io_write_all(fd, received, npages);
}

int prefault_learn_receive(int fd)
{
    struct learned_head h;
    if (io_read_exact(fd, &h, sizeof h) != 0 || h.magic != LEARNED_MAGIC || h.npages != npages ||
        io_read_exact(fd, received, npages) != 0)
        return -1;
    if (++reports == 0)
        reports = 1;
    for (uint32_t i = 0; i < npages; i++) {
        if (!received[i])
            continue;
        int stale = !seen[i] || (uint16_t)(reports - seen[i]) >= WINDOW;
        classes[i] = stale ? received[i] : classes[i] | received[i];
        seen[i] = reports;
    }
    return 0;
}
