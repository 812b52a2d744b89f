/* msh_scan.h: a bounds-checked cursor over an MSH file held in memory, for the MSH reader only.
 *
 * It tokenises the ASCII parts (numbers, words, quoted names), loads the little-endian binary
 * parts, and formats errors that point at a file position: "name:LINE: ..." in ASCII files,
 * "name: byte N: ..." in binary ones. It knows nothing of nodes or elements.
 */
#ifndef MESH_MSH_SCAN_H
#define MESH_MSH_SCAN_H

#include <stddef.h>
#include <stdint.h>
#include <string.h>

#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
#error "the MSH binary loaders assume a little-endian host"
#endif

struct msh_scan {
    const char *buf; /* borrowed: the whole file */
    size_t len;
    size_t pos;      /* next byte to read */
    size_t tok;      /* start of the token or record being read: where errors point */
    const char *name;
    int binary;      /* report byte offsets instead of line numbers */
    char *err;
    size_t errlen;
};

void msh_scan_init(struct msh_scan *s, const char *buf, size_t len, const char *name,
                   char *err, size_t errlen);

/* Formats "name:LINE: message" (or "name: byte N: message") pointing at byte `at` into s->err.
 * Returns MESH_EINVAL so that callers can `return msh_scan_error(...)`. */
int msh_scan_error(struct msh_scan *s, size_t at, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* Skips blanks and line ends. Returns 1 if input remains. */
int msh_scan_more(struct msh_scan *s);

/* Whitespace-separated numbers. `what` names the expected value in an error ("a node tag"). */
int msh_scan_u64(struct msh_scan *s, uint64_t *v, const char *what);
int msh_scan_int(struct msh_scan *s, int *v, const char *what);
int msh_scan_double(struct msh_scan *s, double *v, const char *what);

/* The next whitespace-delimited word (borrowed, not NUL-terminated); error at end of input. */
int msh_scan_word(struct msh_scan *s, const char **w, size_t *n, const char *what);
/* Requires the next word to be exactly `word` ("$EndNodes"). */
int msh_scan_expect(struct msh_scan *s, const char *word);
/* Skips blanks to the end of the line and past its '\n' (binary data starts after it); anything
 * else on the line is an error. */
int msh_scan_eol(struct msh_scan *s);
/* A double-quoted string on the current line, copied NUL-terminated into out[outlen]. */
int msh_scan_quoted(struct msh_scan *s, char *out, size_t outlen, const char *what);

/* Requires n more bytes of binary data; s->tok is set to the current position. */
int msh_scan_need(struct msh_scan *s, size_t n, const char *what);

/* Unchecked little-endian loads: call msh_scan_need() first. */
static inline int32_t msh_load_i32(const char *p)
{
    int32_t v;
    memcpy(&v, p, sizeof(v));
    return v;
}
static inline double msh_load_f64(const char *p)
{
    double v;
    memcpy(&v, p, sizeof(v));
    return v;
}
/* An unsigned size_t of the writer's width (4 or 8 bytes, from the data-size field). */
static inline uint64_t msh_load_szt(const char *p, int width)
{
    if (width == 8) {
        uint64_t v;
        memcpy(&v, p, sizeof(v));
        return v;
    } else {
        uint32_t v;
        memcpy(&v, p, sizeof(v));
        return v;
    }
}

#endif
