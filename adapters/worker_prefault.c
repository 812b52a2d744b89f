/* worker_prefault.c: the pages an evaluation touches, learned from the evaluations themselves
 * and made present by the next evaluation child while it waits for its request (worker_zygote.c,
 * "the evaluation child forked ahead").
 *
 * Why: what a forked evaluation pays over the same meshing in-process is the first access of
 * each page in its new address space. Measured on the paravirtualized VM the benchmarks ran on:
 * a page fault costs 10-16 µs of the guest's CPU and 30-45 µs of wall time, a copy-on-write one
 * about 13 µs of CPU, and even a page already mapped costs 1-5 µs at its first access; an
 * evaluation of the bundled fillet takes about 500 faults. A child that makes those pages
 * present and touches them while parked takes that time off the request's path.
 *
 * Which pages: a child that learns (the zygote asks a few of them, see PREFAULT_LEARN), after
 * its answer is written, reads its own /proc/self/pagemap over the zygote's mappings. A present
 * file page was read (fork copies no page-table entries of a file mapping without private
 * copies); a present private page mapped by this process alone was written (copied at the
 * first write, or the heap's copy taken by the parked child). The zygote keeps the union in
 * static arrays: it allocates nothing after its load. A page the zygote's table does not cover
 * (the heap's growth, new mappings) is left to its fault.
 *
 * Same request, same mesh: nothing here changes a byte the mesher can read (reads, and
 * copy-on-write copies of unchanged contents) or an address it is given, so the meshes cannot
 * depend on what was learned or touched.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <malloc.h>
#include <stdint.h>
#include <stdio.h>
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
#define CLASS_READ 1          /* a file page the evaluation read */
#define CLASS_WRITE 2         /* a private page it wrote */
/* The first evaluations of a geometry learn, then one in LEARN_EVERY: a new algorithm's code
 * comes in without every child paying for the pagemap read (about a millisecond). */
#define LEARN_FIRST 6
#define LEARN_EVERY 32

struct map {
    uintptr_t lo, hi;
    uint32_t base;        /* its first page's index in the class arrays */
    int private_writable; /* rw-p: a written page can be copied ahead */
};

static struct map maps[MAPS_MAX];
static size_t nmaps;
static uint32_t npages;
static uint8_t classes[PAGES_MAX]; /* the union learned so far */
static uint8_t received[PAGES_MAX]; /* one child's report */
static char maps_text[1 << 19];
static unsigned evaluations;
/* Where the heap began (before the mesher's initialisation): until something is learned, a
 * parked child copies the heap up to the break. */
static uintptr_t heap_lo;
static uintptr_t maps_hi_heap;

int prefault_mode = PREFAULT_DEFAULT;

void prefault_heap_start(void)
{
    heap_lo = (uintptr_t)sbrk(0);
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

/* After the load, before the first fork (so every child starts from the same state): the
 * allocator keeps what the evaluations allocate in one heap that is never trimmed, and that
 * heap is extended now by HEAP_RESERVE bytes the zygote never touches. An evaluation's
 * allocations then land on pages that already belong to the zygote's mappings, which the
 * parked child can copy ahead once learned, instead of on pages the kernel maps afresh at each
 * evaluation (the heap's growth, and the mappings glibc makes and unmaps for blocks of 128 KiB
 * and more). Only address space: the reserve costs the zygote no memory, and an evaluation's
 * memory limit counts from the zygote's size. */
#define HEAP_RESERVE (64u << 20)
static uintptr_t heap_hi; /* the break before the reserve */

void prefault_heap_reserve(void)
{
    heap_hi = (uintptr_t)sbrk(0);
    if (!(prefault_mode & PREFAULT_RESERVE))
        return;
    mallopt(M_MMAP_THRESHOLD, 32 << 20); /* glibc's largest */
    mallopt(M_TRIM_THRESHOLD, INT_MAX);
    mallopt(M_TOP_PAD, HEAP_RESERVE);
    /* One allocation larger than all the free space the heap has makes malloc extend it (by
     * the pad). */
    struct mallinfo2 mi = mallinfo2();
    void *p = malloc(mi.fordblks + 4096);
    fprintf(stderr, "DEBUG fordblks %zu p %p brk %p\n", mi.fordblks, p, sbrk(0));
    free(p);
    mallopt(M_TOP_PAD, 128 << 10); /* back to glibc's default */
    fprintf(stderr, "DEBUG reserve: heap_lo %lx heap_hi %lx keepcost %zu brk now %p arena %zu\n", (unsigned long)heap_lo, (unsigned long)heap_hi, mi.keepcost, sbrk(0), mi.arena);
}

void prefault_init(void)
{
    maps_hi_heap = (uintptr_t)sbrk(0);
    nmaps = npages = 0;
    if (!(prefault_mode & PREFAULT_LEARNED) || read_maps() != 0)
        return;
    for (char *line = maps_text; *line && nmaps < MAPS_MAX;) {
        char *nl = strchr(line, '\n');
        if (nl)
            *nl = '\0';
        char *p;
        uintptr_t lo = strtoul(line, &p, 16), hi = strtoul(p + 1, &p, 16);
        const char *perm = p + 1;
        /* The kernel's pages: no faults to save. (The stack's mapping only grows: what it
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
    unsigned k = evaluations++;
    return npages && (k < LEARN_FIRST || k % LEARN_EVERY == 0);
}

/* madvise(advice) on each run of pages of map m whose class has `bit`. */
static void runs(const struct map *m, uint8_t bit, int advice)
{
    uint32_t n = (uint32_t)((m->hi - m->lo) / PAGE);
    for (uint32_t i = 0; i < n;) {
        if (!(classes[m->base + i] & bit)) {
            i++;
            continue;
        }
        uint32_t j = i;
        while (j < n && (classes[m->base + j] & bit))
            j++;
        madvise((void *)(m->lo + (uintptr_t)i * PAGE), (size_t)(j - i) * PAGE, advice);
        i = j;
    }
}

void prefault_touch(void)
{
    /* Only advice: a kernel before 5.14 says EINVAL, and a page it cannot populate is left to
     * its fault. */
    if (prefault_mode & PREFAULT_HEAP) {
        uintptr_t lo = heap_lo & ~(uintptr_t)(PAGE - 1), hi = heap_hi;
        if (hi > lo)
            madvise((void *)lo, hi - lo, MADV_POPULATE_WRITE);
    }
    volatile unsigned sink = 0;
    for (size_t k = 0; k < nmaps; k++) {
        const struct map *m = &maps[k];
        if (m->private_writable)
            runs(m, CLASS_WRITE, MADV_POPULATE_WRITE);
        if (prefault_mode & PREFAULT_POPULATE_READ)
            runs(m, CLASS_READ, MADV_POPULATE_READ);
        if (!(prefault_mode & PREFAULT_TOUCH))
            continue;
        /* The first access of a page already mapped still costs: read one byte of each. The
         * table is the zygote's, whose mappings have not changed since (it maps nothing after
         * its load), so every address read is mapped and readable. */
        uint32_t n = (uint32_t)((m->hi - m->lo) / PAGE);
        for (uint32_t i = 0; i < n; i++)
            if (classes[m->base + i])
                sink += *(volatile const unsigned char *)(m->lo + (uintptr_t)i * PAGE);
    }
    (void)sink;
}

/* What a learning child writes after its answer: this, then `npages` class bytes. */
struct learned_head {
    uint32_t magic;
    uint32_t npages;
};
#define LEARNED_MAGIC 0x70616765u

static uint8_t dbg_before[PAGES_MAX];
static void snap(uint8_t *out)
{
    int pm = open("/proc/self/pagemap", O_RDONLY | O_CLOEXEC);
    if (pm < 0) return;
    uint64_t e[512];
    for (size_t k = 0; k < nmaps; k++) {
        const struct map *m = &maps[k];
        uint32_t n = (uint32_t)((m->hi - m->lo) / PAGE);
        for (uint32_t i = 0; i < n;) {
            uint32_t c = n - i < 512 ? n - i : 512;
            ssize_t got = pread(pm, e, c * 8, (off_t)((m->lo / PAGE + i) * 8));
            for (uint32_t j = 0; j < c; j++) { uint64_t v = (ssize_t)(j * 8) < got ? e[j] : 0;
                out[m->base + i + j] = (uint8_t)((v >> 63 & 1) | (v >> 61 & 1) << 1 | (v >> 56 & 1) << 2); }
            i += c;
        }
    }
    close(pm);
}
void prefault_debug_before(void) { prctl(PR_SET_DUMPABLE, 1, 0, 0, 0); snap(dbg_before); }
void prefault_learn_report(int fd)
{
    {   static uint8_t now[PAGES_MAX]; snap(now);
        for (size_t k = 0; k < nmaps; k++) { const struct map *m = &maps[k]; uint32_t n = (uint32_t)((m->hi - m->lo) / PAGE); unsigned np = 0, nx = 0, nc = 0, nb = 0; for (uint32_t i = 0; i < n; i++) { nc += classes[m->base + i] != 0; nb += dbg_before[m->base + i] & 1; }
            for (uint32_t i = 0; i < n; i++) { uint8_t b = dbg_before[m->base + i], a = now[m->base + i];
                if ((a & 1) && !(b & 1)) np++; else if ((a & 4) && !(b & 4)) nx++; }
            if (np || nx) { char out[200]; int o = snprintf(out, sizeof out, "DEBUG eval %u map %zu %lx-%lx pw %d: classed %u present before %u newly present %u newly exclusive %u\n", evaluations, k, (unsigned long)m->lo, (unsigned long)m->hi, m->private_writable, nc, nb, np, nx); if (write(2, out, (size_t)o)) {} }
        }
    }
    /* A process that changed its user (the sandbox's drop from root) is not dumpable, and its
     * /proc files then belong to root: pagemap would refuse it. Dumpable again, for the
     * moment before its exit, once its answer is sent; Landlock keeps the other geometries'
     * processes from tracing it all the same. */
    prctl(PR_SET_DUMPABLE, 1, 0, 0, 0);
    int pm = open("/proc/self/pagemap", O_RDONLY | O_CLOEXEC);
    if (pm < 0)
        return;
    uint64_t e[512];
    for (size_t k = 0; k < nmaps; k++) {
        const struct map *m = &maps[k];
        uint32_t n = (uint32_t)((m->hi - m->lo) / PAGE);
        for (uint32_t i = 0; i < n;) {
            uint32_t c = n - i < 512 ? n - i : 512;
            off_t at = (off_t)((m->lo / PAGE + i) * sizeof e[0]);
            ssize_t got = pread(pm, e, c * sizeof e[0], at);
            uint32_t have = got > 0 ? (uint32_t)((size_t)got / sizeof e[0]) : 0;
            for (uint32_t j = 0; j < c; j++) {
                uint64_t v = j < have ? e[j] : 0;
                uint8_t cls = 0;
                if (v >> 63 & 1) /* present */
                    cls = v >> 61 & 1 ? CLASS_READ : (v >> 56 & 1) ? CLASS_WRITE : 0;
                received[m->base + i + j] = cls;
            }
            i += c;
        }
    }
    close(pm);
    {   /* DEBUG: maps now vs the table */
        char buf[1 << 16]; int fd2 = open("/proc/self/maps", O_RDONLY); ssize_t k = 0, r; while ((r = read(fd2, buf + k, sizeof buf - 1 - (size_t)k)) > 0) k += r; close(fd2);
        buf[k > 0 ? k : 0] = 0; char out[256];
        int o = snprintf(out, sizeof out, "DEBUG brk grew %ld KB\n", (long)(((uintptr_t)sbrk(0) - maps_hi_heap) / 1024)); if (write(2, out, (size_t)o)) {}
        for (char *line = buf; *line;) { char *nl = strchr(line, '\n'); if (nl) *nl = 0; char *q; uintptr_t lo = strtoul(line, &q, 16), hi = strtoul(q + 1, &q, 16);
            int found = 0; for (size_t z = 0; z < nmaps; z++) if (maps[z].lo == lo && maps[z].hi == hi) found = 1;
            if (!found) { o = snprintf(out, sizeof out, "DEBUG new/changed map %s (%lu KB)\n", line, (unsigned long)((hi - lo) / 1024)); if (write(2, out, (size_t)o)) {} }
            if (!nl) { break; } line = nl + 1; }
    }
    struct learned_head h = {LEARNED_MAGIC, npages};
    if (io_write_all(fd, &h, sizeof h) == 0)
        io_write_all(fd, received, npages);
}

int prefault_learn_receive(int fd)
{
    struct learned_head h;
    if (io_read_exact(fd, &h, sizeof h) != 0 || h.magic != LEARNED_MAGIC || h.npages != npages ||
        io_read_exact(fd, received, npages) != 0)
        return -1;
    for (uint32_t i = 0; i < npages; i++)
        classes[i] |= received[i];
    return 0;
}

size_t prefault_pages(void)
{
    size_t n = 0;
    for (uint32_t i = 0; i < npages; i++)
        n += classes[i] != 0;
    return n;
}
