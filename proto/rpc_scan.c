/* rpc_scan.c: the common request read without jansson's parser (rpc_scan.h).
 *
 * Nearly every request is a flat object of short ASCII strings and integers, such as
 * {"jsonrpc":"2.0","id":7,"method":"job.get","params":{"job":3}}, and jansson's parser, which
 * reads a byte at a time through callbacks, costs more than everything else the daemon does
 * for a job.get from its cache. rpc_scan_request reads exactly that shape and builds the tree
 * json_loadb would build of it, members in the same order. Anything else (an escape, a byte
 * outside printable ASCII in a string, a real, an array, an object nested deeper than params, a
 * duplicate key, anything malformed) it leaves to json_loadb, whose answers and messages are
 * the protocol's: what is accepted here is a subset of what jansson accepts, with the same
 * meaning (tests/test_rpc.c and tests/fuzz/fuzz_rpc.c compare the two). */
#include "rpc_scan.h"

#include <string.h>

struct scan {
    const char *p, *end;
};

static void scan_space(struct scan *s)
{
    while (s->p < s->end && (*s->p == ' ' || *s->p == '\t' || *s->p == '\n' || *s->p == '\r'))
        s->p++;
}

/* A string of printable ASCII without escapes: [*str, *str + *len). 0, or -1. */
static int scan_string(struct scan *s, const char **str, size_t *len)
{
    const char *q;
    if (s->p >= s->end || *s->p != '"')
        return -1;
    for (q = s->p + 1; q < s->end && *q != '"'; q++)
        if (*q < 0x20 || *q > 0x7e || *q == '\\')
            return -1;
    if (q >= s->end)
        return -1;
    *str = s->p + 1;
    *len = (size_t)(q - *str);
    s->p = q + 1;
    return 0;
}

/* Whether the scalar that ended at s->p is followed by what may follow a value. */
static int scan_delimited(const struct scan *s)
{
    return s->p >= s->end || (*s->p && strchr(" \t\n\r,}", *s->p));
}

/* An integer of at most 18 digits (no leading zero, no fraction, no exponent: those are
 * jansson's), a string of scan_string's kind, true, false or null. New reference, or NULL. */
static json_t *scan_scalar(struct scan *s)
{
    const char *str;
    size_t len;
    if (s->p >= s->end)
        return NULL;
    if (*s->p == '"')
        return scan_string(s, &str, &len) == 0 ? json_stringn_nocheck(str, len) : NULL;
    if (*s->p == '-' || (*s->p >= '0' && *s->p <= '9')) {
        int neg = *s->p == '-';
        json_int_t v = 0;
        const char *d = s->p + neg, *q = d;
        while (q < s->end && *q >= '0' && *q <= '9' && q - d < 18)
            v = v * 10 + (*q++ - '0');
        if (q == d || (*d == '0' && q - d > 1))
            return NULL;
        s->p = q;
        if (!scan_delimited(s))
            return NULL; /* a fraction, an exponent, a 19th digit */
        return json_integer(neg ? -v : v);
    }
    static const struct {
        const char *word;
        size_t len;
    } words[] = {{"true", 4}, {"false", 5}, {"null", 4}};
    for (size_t i = 0; i < 3; i++)
        if ((size_t)(s->end - s->p) >= words[i].len &&
            !memcmp(s->p, words[i].word, words[i].len)) {
            s->p += words[i].len;
            if (!scan_delimited(s))
                return NULL;
            return i == 0 ? json_true() : i == 1 ? json_false() : json_null();
        }
    return NULL;
}

/* An object of scalars, whose values may be objects of scalars themselves at depth 0 (params).
 * New reference, or NULL. */
static json_t *scan_object(struct scan *s, int depth)
{
    json_t *o;
    if (s->p >= s->end || *s->p != '{' || !(o = json_object()))
        return NULL;
    s->p++;
    scan_space(s);
    if (s->p < s->end && *s->p == '}') {
        s->p++;
        return o;
    }
    for (;;) {
        const char *key;
        size_t klen;
        json_t *v;
        if (scan_string(s, &key, &klen) < 0)
            break;
        scan_space(s);
        if (s->p >= s->end || *s->p != ':')
            break;
        s->p++;
        scan_space(s);
        v = depth == 0 && s->p < s->end && *s->p == '{' ? scan_object(s, 1) : scan_scalar(s);
        /* A duplicate is jansson's to refuse, with its message. */
        if (!v || json_object_getn(o, key, klen) ||
            json_object_setn_new_nocheck(o, key, klen, v) < 0) {
            json_decref(v);
            break;
        }
        scan_space(s);
        if (s->p < s->end && *s->p == ',') {
            s->p++;
            scan_space(s);
            continue;
        }
        if (s->p < s->end && *s->p == '}') {
            s->p++;
            return o;
        }
        break;
    }
    json_decref(o);
    return NULL;
}

json_t *rpc_scan_request(const char *line, size_t len)
{
    struct scan s = {line, line + len};
    json_t *root;
    scan_space(&s);
    root = scan_object(&s, 0);
    scan_space(&s);
    if (root && s.p != s.end) {
        json_decref(root);
        return NULL;
    }
    return root;
}
