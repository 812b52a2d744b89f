/* msh_scan.c: tokens, numbers and positioned errors over an in-memory MSH file (msh_scan.h).
 * The number scanners are the ASCII reader's hot path: no sscanf, no copies on the common path.
 */
#include "msh_scan.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#include "mesh.h"

void msh_scan_init(struct msh_scan *s, const char *buf, size_t len, const char *name,
                   char *err, size_t errlen)
{
    memset(s, 0, sizeof(*s));
    s->buf = buf;
    s->len = len;
    s->name = name ? name : "<buffer>";
    s->err = err;
    s->errlen = errlen;
}

int msh_scan_error(struct msh_scan *s, size_t at, const char *fmt, ...)
{
    va_list ap;
    int n;

    if (!s->err || !s->errlen)
        return MESH_EINVAL;
    if (at > s->len)
        at = s->len;
    if (s->binary) {
        n = snprintf(s->err, s->errlen, "%s: byte %zu: ", s->name, at);
    } else {
        /* Line numbers are counted only when an error is reported, keeping them off the
         * parsing hot path. */
        size_t line = 1;
        const char *p = s->buf, *end = s->buf + at;
        while (p < end && (p = memchr(p, '\n', (size_t)(end - p))) != NULL) {
            line++;
            p++;
        }
        n = snprintf(s->err, s->errlen, "%s:%zu: ", s->name, line);
    }
    if (n < 0 || (size_t)n >= s->errlen)
        return MESH_EINVAL;
    va_start(ap, fmt);
    vsnprintf(s->err + n, s->errlen - (size_t)n, fmt, ap);
    va_end(ap);
    return MESH_EINVAL;
}

static int is_space(char c)
{
    return c == ' ' || c == '\n' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
}

int msh_scan_more(struct msh_scan *s)
{
    while (s->pos < s->len && is_space(s->buf[s->pos]))
        s->pos++;
    return s->pos < s->len;
}

/* Length of the word starting at s->pos. */
static size_t word_len(const struct msh_scan *s)
{
    size_t e = s->pos;
    while (e < s->len && !is_space(s->buf[e]))
        e++;
    return e - s->pos;
}

/* "expected WHAT, found 'TOKEN'" for the word at s->tok (printable prefix only). */
static int error_found(struct msh_scan *s, const char *what)
{
    char shown[32];
    size_t i, n = 0, save = s->pos;

    s->pos = s->tok;
    if (s->tok >= s->len)
        return msh_scan_error(s, s->tok, "expected %s, found end of file", what);
    n = word_len(s);
    s->pos = save;
    if (n == 0)
        n = 1;
    if (n > sizeof(shown) - 4)
        n = sizeof(shown) - 4;
    for (i = 0; i < n; i++) {
        unsigned char c = (unsigned char)s->buf[s->tok + i];
        shown[i] = (c >= 0x20 && c < 0x7f) ? (char)c : '?';
    }
    shown[n] = 0;
    return msh_scan_error(s, s->tok, "expected %s, found '%s'", what, shown);
}

int msh_scan_u64(struct msh_scan *s, uint64_t *v, const char *what)
{
    const char *p, *end;
    uint64_t x = 0;

    msh_scan_more(s);
    s->tok = s->pos;
    p = s->buf + s->pos;
    end = s->buf + s->len;
    if (p == end || (unsigned)(*p - '0') > 9)
        return error_found(s, what);
    for (; p < end && (unsigned)(*p - '0') <= 9; p++) {
        unsigned d = (unsigned)(*p - '0');
        if (x > (UINT64_MAX - d) / 10)
            return msh_scan_error(s, s->tok, "%s is too large", what);
        x = x * 10 + d;
    }
    if (p < end && !is_space(*p))
        return error_found(s, what);
    s->pos = (size_t)(p - s->buf);
    *v = x;
    return 0;
}

int msh_scan_int(struct msh_scan *s, int *v, const char *what)
{
    const char *p, *end;
    int neg = 0;
    int64_t x = 0;

    msh_scan_more(s);
    s->tok = s->pos;
    p = s->buf + s->pos;
    end = s->buf + s->len;
    if (p < end && (*p == '-' || *p == '+'))
        neg = *p++ == '-';
    if (p == end || (unsigned)(*p - '0') > 9)
        return error_found(s, what);
    for (; p < end && (unsigned)(*p - '0') <= 9; p++) {
        x = x * 10 + (*p - '0');
        if (x > (int64_t)INT32_MAX + 1)
            return msh_scan_error(s, s->tok, "%s is out of range", what);
    }
    if (p < end && !is_space(*p))
        return error_found(s, what);
    if (neg)
        x = -x;
    if (x > INT32_MAX)
        return msh_scan_error(s, s->tok, "%s is out of range", what);
    s->pos = (size_t)(p - s->buf);
    *v = (int)x;
    return 0;
}

/* Exact powers of ten: every one up to 1e22 is a double (Clinger's fast path). */
static const double pow10_exact[] = {
    1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,  1e10, 1e11,
    1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
};

/* Decimal to double. A mantissa below 2^53 with a decimal exponent within ±22 is converted with
 * one correctly rounded multiply or divide, which gives strtod's answer exactly; anything else
 * (17-digit coordinates, large exponents, inf/nan spellings) is handed to strtod on a bounded,
 * NUL-terminated copy, because the file buffer itself is not NUL-terminated. */
int msh_scan_double(struct msh_scan *s, double *v, const char *what)
{
    const char *p, *start, *end;
    uint64_t mant = 0;
    int ndig = 0, exp10 = 0, neg = 0, any = 0, exact = 1;
    size_t n;
    double x;

    msh_scan_more(s);
    s->tok = s->pos;
    n = word_len(s);
    if (n == 0)
        return error_found(s, what);
    start = p = s->buf + s->pos;
    end = start + n;
    if (*p == '-' || *p == '+')
        neg = *p++ == '-';
    for (; p < end && (unsigned)(*p - '0') <= 9; p++, any = 1) {
        if (ndig < 19) {
            mant = mant * 10 + (uint64_t)(*p - '0');
            ndig += mant != 0;
        } else {
            exact = 0;
        }
    }
    if (p < end && *p == '.') {
        for (p++; p < end && (unsigned)(*p - '0') <= 9; p++, any = 1) {
            if (ndig < 19) {
                mant = mant * 10 + (uint64_t)(*p - '0');
                ndig += mant != 0;
                exp10--;
            } else {
                exact = 0;
            }
        }
    }
    if (any && p < end && (*p == 'e' || *p == 'E')) {
        int eneg = 0, e = 0, edig = 0;
        p++;
        if (p < end && (*p == '-' || *p == '+'))
            eneg = *p++ == '-';
        for (; p < end && (unsigned)(*p - '0') <= 9; p++, edig++)
            if (e < 10000)
                e = e * 10 + (*p - '0');
        if (!edig)
            any = 0;
        exp10 += eneg ? -e : e;
    }
    if (any && p == end && exact && mant <= (UINT64_C(1) << 53) && exp10 >= -22 &&
        exp10 <= 22) {
        x = (double)mant;
        x = exp10 < 0 ? x / pow10_exact[-exp10] : x * pow10_exact[exp10];
        *v = neg ? -x : x;
        s->pos += n;
        return 0;
    } else {
        char copy[128];
        char *stop;
        if (n >= sizeof(copy))
            return msh_scan_error(s, s->tok, "expected %s, found a %zu-character word", what, n);
        memcpy(copy, start, n);
        copy[n] = 0;
        errno = 0;
        x = strtod(copy, &stop);
        if (stop != copy + n)
            return error_found(s, what);
        if (!isfinite(x))
            return msh_scan_error(s, s->tok, "%s is not a finite number", what);
        *v = x;
        s->pos += n;
        return 0;
    }
}

int msh_scan_word(struct msh_scan *s, const char **w, size_t *n, const char *what)
{
    msh_scan_more(s);
    s->tok = s->pos;
    if (s->pos >= s->len)
        return error_found(s, what);
    *n = word_len(s);
    *w = s->buf + s->pos;
    s->pos += *n;
    return 0;
}

int msh_scan_expect(struct msh_scan *s, const char *word)
{
    const char *w = NULL;
    size_t n = 0, len = strlen(word);
    int rc = msh_scan_word(s, &w, &n, word);

    if (rc < 0)
        return rc;
    if (n != len || memcmp(w, word, len) != 0)
        return error_found(s, word);
    return 0;
}

int msh_scan_eol(struct msh_scan *s)
{
    while (s->pos < s->len && (s->buf[s->pos] == ' ' || s->buf[s->pos] == '\t' ||
                               s->buf[s->pos] == '\r'))
        s->pos++;
    if (s->pos >= s->len)
        return 0;
    if (s->buf[s->pos] != '\n') {
        s->tok = s->pos;
        return error_found(s, "the end of the line");
    }
    s->pos++;
    return 0;
}

int msh_scan_quoted(struct msh_scan *s, char *out, size_t outlen, const char *what)
{
    size_t i, n;

    while (s->pos < s->len && (s->buf[s->pos] == ' ' || s->buf[s->pos] == '\t'))
        s->pos++;
    s->tok = s->pos;
    if (s->pos >= s->len || s->buf[s->pos] != '"')
        return error_found(s, what);
    for (i = s->pos + 1; i < s->len && s->buf[i] != '"' && s->buf[i] != '\n'; i++)
        ;
    if (i >= s->len || s->buf[i] != '"')
        return msh_scan_error(s, s->tok, "%s has no closing '\"' on its line", what);
    n = i - s->pos - 1;
    if (n >= outlen)
        return msh_scan_error(s, s->tok, "%s is longer than %zu characters", what, outlen - 1);
    memcpy(out, s->buf + s->pos + 1, n);
    out[n] = 0;
    s->pos = i + 1;
    return 0;
}

int msh_scan_need(struct msh_scan *s, size_t n, const char *what)
{
    s->tok = s->pos;
    if (n > s->len - s->pos)
        return msh_scan_error(s, s->pos, "%s needs %zu bytes but only %zu remain", what, n,
                              s->len - s->pos);
    return 0;
}
