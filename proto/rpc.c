/* rpc.c: JSON-RPC 2.0 over lines (proto/PROTOCOL.md): framing, request decoding, line
 * builders and parameter readers. Pure functions over bytes and jansson values; the daemon
 * and the client own the sockets. */
#include "rpc.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../util/utf8.h"
#include "rpc_scan.h"

const char *rpc_code_name(int code)
{
    switch (code) {
    case RPC_PARSE_ERROR: return "parse error";
    case RPC_INVALID_REQUEST: return "invalid request";
    case RPC_METHOD_NOT_FOUND: return "method not found";
    case RPC_INVALID_PARAMS: return "invalid params";
    case RPC_INTERNAL_ERROR: return "internal error";
    case RPC_UNAUTHORIZED: return "unauthorized";
    case RPC_LIMIT_EXCEEDED: return "limit exceeded";
    case RPC_JOB_NOT_FOUND: return "job not found";
    case RPC_UNKNOWN_ADAPTER: return "unknown adapter";
    case RPC_INVALID_GEOMETRY: return "invalid geometry";
    case RPC_SHUTTING_DOWN: return "shutting down";
    case RPC_JOB_STATE: return "job state";
    }
    return "unknown error";
}

/* A message or field quoting a user's name and cut to fit its buffer can end inside a UTF-8
 * character, and jansson refuses to encode such a string: the answer would be lost. */
static void error_scrub(struct rpc_error *e)
{
    utf8_scrub(e->message);
    utf8_scrub(e->field);
}

int rpc_error_set(struct rpc_error *e, int code, const char *field, const char *fmt, ...)
{
    va_list ap;
    if (!e)
        return -1;
    e->code = code;
    e->limit = NULL;
    e->max = 0;
    snprintf(e->field, sizeof e->field, "%s", field ? field : "");
    va_start(ap, fmt);
    vsnprintf(e->message, sizeof e->message, fmt, ap);
    va_end(ap);
    error_scrub(e);
    return -1;
}

int rpc_error_limit(struct rpc_error *e, const char *field, const char *limit, long long max,
                    const char *fmt, ...)
{
    va_list ap;
    if (!e)
        return -1;
    e->code = RPC_LIMIT_EXCEEDED;
    e->limit = limit;
    e->max = max;
    snprintf(e->field, sizeof e->field, "%s", field ? field : "");
    va_start(ap, fmt);
    vsnprintf(e->message, sizeof e->message, fmt, ap);
    va_end(ap);
    error_scrub(e);
    return -1;
}

void rpc_field_path(char *buf, size_t len, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(buf, len, fmt, ap);
    va_end(ap);
    if (len > 0)
        utf8_scrub(buf);
}

void rpc_list_add(char *buf, size_t len, size_t *used, const char *name)
{
    if (*used < len)
        *used += (size_t)snprintf(buf + *used, len - *used, "%s%s", *used ? ", " : "", name);
}

/* The NULL-terminated `names` as a list for a message. */
static void names_list(char *buf, size_t len, const char *const *names)
{
    size_t used = 0;
    buf[0] = '\0';
    for (size_t i = 0; names[i]; i++)
        rpc_list_add(buf, len, &used, names[i]);
}

/* ---- line framing ---- */

int rpc_framer_init(struct rpc_framer *f, size_t max_line)
{
    memset(f, 0, sizeof *f);
    f->max_line = max_line ? max_line : 1;
    /* Grows on demand (doubling, at most max_line + 1 bytes), so that an idle connection with
     * a 16 MiB limit costs nothing. */
    buf_init(&f->line, f->max_line);
    return 0;
}

void rpc_framer_free(struct rpc_framer *f)
{
    buf_free(&f->line);
    memset(f, 0, sizeof *f);
}

void rpc_framer_shrink(struct rpc_framer *f)
{
    if (f->returned) { /* the line handed out last is no longer needed */
        buf_reset(&f->line);
        f->returned = 0;
    }
    if (f->line.len == 0 && f->line.cap > RPC_FRAMER_KEEP) {
        buf_free(&f->line);
        buf_init(&f->line, f->max_line);
    }
}

int rpc_framer_next(struct rpc_framer *f, const char *data, size_t len, size_t *consumed,
                    const char **line, size_t *linelen)
{
    size_t off = 0;

    /* The line returned by the previous call is no longer needed: a large one's buffer goes
     * back now, so a connection that once sent 16 MiB does not keep 16 MiB. */
    rpc_framer_shrink(f);
    *line = NULL;
    *linelen = 0;
    for (;;) {
        const char *nl;
        size_t chunk;

        if (off >= len) {
            *consumed = len;
            return RPC_FRAME_NEED_MORE;
        }
        nl = memchr(data + off, '\n', len - off);
        if (f->discarding) {
            if (!nl) {
                *consumed = len;
                return RPC_FRAME_NEED_MORE;
            }
            f->discarding = 0;
            off = (size_t)(nl - data) + 1;
            continue;
        }
        chunk = nl ? (size_t)(nl - (data + off)) : len - off;
        if (chunk > f->max_line - f->line.len) {
            /* Reported as soon as the limit is passed, not at the LF: the peer may never
             * send one, and the answer should not wait for 16 MiB of garbage. */
            buf_reset(&f->line);
            if (nl) {
                *consumed = (size_t)(nl - data) + 1;
            } else {
                f->discarding = 1;
                *consumed = len;
            }
            return RPC_FRAME_TOO_LONG;
        }
        if (!nl) {
            if (buf_append(&f->line, data + off, chunk) < 0)
                return -1;
            *consumed = len;
            return RPC_FRAME_NEED_MORE;
        }
        *consumed = (size_t)(nl - data) + 1;
        if (f->line.len == 0) {
            *line = data + off; /* the common case: the whole line arrived in one read */
            *linelen = chunk;
        } else {
            if (buf_append(&f->line, data + off, chunk) < 0)
                return -1;
            *line = f->line.data;
            *linelen = f->line.len;
            f->returned = 1; /* emptied at the next call: *line points into it */
        }
        if (*linelen && (*line)[*linelen - 1] == '\r')
            (*linelen)--;
        if (*linelen == 0) { /* blank lines (an interactive user's Enter) are not requests */
            off = *consumed;
            rpc_framer_shrink(f);
            continue;
        }
        return RPC_FRAME_LINE;
    }
}

/* ---- requests ---- */

static int id_is_valid(const json_t *id)
{
    return json_is_string(id) || json_is_integer(id) || json_is_null(id);
}

/* The most JSON values a request may hold. The largest requests are a geometry (one string)
 * with at most 64 files, 32 variables, 200 areas and a curve count per curve; jansson spends
 * about 130 bytes on an empty array, so a 16 MiB line of them would be a 700 MB tree. */
#define RPC_MAX_VALUES 100000

/* Whether the text holds more than RPC_MAX_VALUES values, counted before parsing as the
 * brackets, commas and colons outside strings (each opens a value, or separates one). */
static int too_many_values(const char *p, size_t len)
{
    size_t n = 0, i;
    int in_string = 0;
    for (i = 0; i < len; i++) {
        char c = p[i];
        if (in_string) {
            if (c == '\\')
                i++;
            else if (c == '"')
                in_string = 0;
        } else if (c == '"') {
            in_string = 1;
        } else if ((c == '[' || c == '{' || c == ',' || c == ':') && ++n > RPC_MAX_VALUES) {
            return 1;
        }
    }
    return 0;
}

int rpc_request_decode(const char *line, size_t len, struct rpc_request *req,
                       struct rpc_error *e)
{
    json_error_t jerr;
    const char *key;
    json_t *v, *id;

    memset(req, 0, sizeof *req);
    if (too_many_values(line, len))
        return rpc_error_set(e, RPC_INVALID_REQUEST, NULL, "request: more than %d JSON values "
                             "(array elements, object members); no request needs that many",
                             RPC_MAX_VALUES);
    /* The common shape without jansson's parser (proto/rpc_scan.h), the same tree; the rest,
     * and every refusal's message, jansson's. */
    req->root = rpc_scan_request(line, len);
    if (!req->root)
        req->root = json_loadb(line, len, JSON_REJECT_DUPLICATES | JSON_DECODE_ANY, &jerr);
    if (!req->root)
        return rpc_error_set(e, RPC_PARSE_ERROR, NULL, "parse error at line %d, column %d: %s",
                             jerr.line, jerr.column, jerr.text);
    if (json_is_array(req->root))
        return rpc_error_set(e, RPC_INVALID_REQUEST, NULL,
                             "request: batch requests (arrays) are not supported");
    if (!json_is_object(req->root))
        return rpc_error_set(e, RPC_INVALID_REQUEST, NULL, "request: expected a JSON object");

    id = json_object_get(req->root, "id");
    if (id) {
        if (!id_is_valid(id))
            return rpc_error_set(e, RPC_INVALID_REQUEST, "request.id",
                                 "request.id: expected a string, an integer or null");
        req->id = id;
        req->has_id = 1;
    }
    v = json_object_get(req->root, "jsonrpc");
    if (!v)
        return rpc_error_set(e, RPC_INVALID_REQUEST, "request.jsonrpc",
                             "request.jsonrpc: missing (expected \"2.0\")");
    if (!json_is_string(v) || strcmp(json_string_value(v), "2.0") != 0)
        return rpc_error_set(e, RPC_INVALID_REQUEST, "request.jsonrpc",
                             "request.jsonrpc: expected \"2.0\"");
    v = json_object_get(req->root, "method");
    if (!v)
        return rpc_error_set(e, RPC_INVALID_REQUEST, "request.method",
                             "request.method: missing");
    if (!json_is_string(v))
        return rpc_error_set(e, RPC_INVALID_REQUEST, "request.method",
                             "request.method: expected a string");
    req->method = json_string_value(v);
    v = json_object_get(req->root, "params");
    if (v) {
        if (!json_is_object(v) && !json_is_array(v))
            return rpc_error_set(e, RPC_INVALID_REQUEST, "request.params",
                                 "request.params: expected an object or an array");
        req->params = v;
    }
    json_object_foreach(req->root, key, v) {
        if (strcmp(key, "jsonrpc") && strcmp(key, "id") && strcmp(key, "method") &&
            strcmp(key, "params")) {
            char field[RPC_FIELD_MAX];
            snprintf(field, sizeof field, "request.%.100s", key);
            return rpc_error_set(e, RPC_INVALID_REQUEST, field,
                                 "request.%.100s: unknown member (jsonrpc, id, method, params)",
                                 key);
        }
    }
    return 0;
}

void rpc_request_free(struct rpc_request *req)
{
    json_decref(req->root);
    memset(req, 0, sizeof *req);
}

/* ---- building lines ---- */

/* An integer as jansson writes it ("%lld"), without printf. Returns its length. */
static size_t int_text(char *out, json_int_t v)
{
    char tmp[24];
    size_t n = 0, i = 0;
    unsigned long long u = v < 0 ? 0ULL - (unsigned long long)v : (unsigned long long)v;
    do
        tmp[n++] = (char)('0' + u % 10);
    while (u /= 10);
    if (v < 0)
        out[i++] = '-';
    while (n)
        out[i++] = tmp[--n];
    return i;
}

int rpc_buf_json(struct buf *out, const json_t *v)
{
    const size_t flags = JSON_COMPACT | JSON_ENCODE_ANY;
    size_t room, n;
    if (buf_reserve(out, 64) < 0)
        return -1;
    if (json_is_integer(v)) { /* an id, a count: the common case, printf's cost for nothing */
        buf_added(out, int_text(out->data + out->len, json_integer_value(v)));
        return 0;
    }
    room = out->cap - out->len - 1;
    n = json_dumpb(v, out->data + out->len, room, flags);
    if (n == 0)
        return -1;
    if (n > room) { /* a long string: once more with room for it */
        if (buf_reserve(out, n + 1) < 0)
            return -1;
        if (json_dumpb(v, out->data + out->len, n, flags) != n)
            return -1;
    }
    buf_added(out, n);
    return 0;
}

/* Steals msg. Compact JSON never contains a raw LF (strings escape it), so appending one is
 * the whole framing. */
static char *dump_line(json_t *msg, size_t *len)
{
    char *s, *line;
    size_t n;

    if (!msg)
        return NULL;
    s = json_dumps(msg, JSON_COMPACT);
    json_decref(msg);
    if (!s)
        return NULL;
    n = strlen(s);
    line = realloc(s, n + 2);
    if (!line) {
        free(s);
        return NULL;
    }
    line[n] = '\n';
    line[n + 1] = '\0';
    if (len)
        *len = n + 1;
    return line;
}

static json_t *envelope(const json_t *id, int with_id)
{
    json_t *m = json_object();
    if (!m)
        return NULL;
    if (json_object_set_new(m, "jsonrpc", json_string("2.0")) < 0 ||
        (with_id && json_object_set_new(m, "id", id ? json_deep_copy(id) : json_null()) < 0)) {
        json_decref(m);
        return NULL;
    }
    return m;
}

char *rpc_result_line(const json_t *id, json_t *result, size_t *len)
{
    json_t *m = envelope(id, 1);
    if (!result)
        result = json_object();
    if (!m || !result || json_object_set_new(m, "result", result) < 0) {
        if (!m)
            json_decref(result);
        json_decref(m);
        return NULL;
    }
    return dump_line(m, len);
}

/* The message as a JSON string. Messages formed by rpc_error_set are valid UTF-8 already; one
 * passed through from elsewhere (a mesher's reason quoting a file's bytes) is scrubbed on a
 * copy rather than refused, so the error still reaches the client. */
static json_t *message_string(const char *message)
{
    json_t *s;
    char *copy;
    if (!message)
        message = "";
    if ((s = json_string(message)))
        return s;
    if (!(copy = strdup(message)))
        return NULL;
    utf8_scrub(copy);
    s = json_string(copy);
    free(copy);
    return s;
}

/* Whether a message goes into a JSON string as it is: printable ASCII, nothing to escape. */
static int message_plain(const char *m)
{
    for (; *m; m++)
        if (*m < 0x20 || *m > 0x7e || *m == '"' || *m == '\\')
            return 0;
    return 1;
}

/* rpc_error_line for a plain message, written as text: the same line jansson would make
 * (members in the order the objects are built below), without building the objects. */
static char *error_line_text(const json_t *id, int code, const char *message, json_t *data,
                             size_t *len)
{
    struct buf b = BUF_INIT;
    char *line = NULL;
    if (buf_reserve(&b, strlen(message) + 96) == 0 &&
        buf_puts(&b, "{\"jsonrpc\":\"2.0\",\"id\":") == 0 &&
        (id ? rpc_buf_json(&b, id) : buf_puts(&b, "null")) == 0 &&
        buf_puts(&b, ",\"error\":{\"code\":") == 0 && buf_reserve(&b, 24) == 0) {
        buf_added(&b, int_text(b.data + b.len, code));
        if (buf_puts(&b, ",\"message\":\"") == 0 && buf_puts(&b, message) == 0 &&
            buf_puts(&b, "\"") == 0 &&
            (!data || (buf_puts(&b, ",\"data\":") == 0 && rpc_buf_json(&b, data) == 0)) &&
            buf_puts(&b, "}}\n") == 0)
            line = buf_detach(&b, len);
    }
    buf_free(&b);
    json_decref(data);
    return line;
}

char *rpc_error_line(const json_t *id, int code, const char *message, json_t *data,
                     size_t *len)
{
    if (message && message_plain(message))
        return error_line_text(id, code, message, data, len);
    json_t *m = envelope(id, 1);
    json_t *err = json_pack("{s:i, s:o}", "code", code, "message", message_string(message));
    if (!m || !err || json_object_set_new(m, "error", err) < 0) {
        json_decref(m);
        if (!m)
            json_decref(err);
        json_decref(data);
        return NULL;
    }
    if (data && json_object_set_new(err, "data", data) < 0) {
        json_decref(m);
        return NULL;
    }
    return dump_line(m, len);
}

char *rpc_error_line_from(const json_t *id, const struct rpc_error *e, size_t *len)
{
    json_t *data = e->field[0] || e->limit ? json_object() : NULL;
    if ((e->field[0] || e->limit) &&
        (!data || (e->field[0] && json_object_set_new(data, "field", json_string(e->field)) < 0) ||
         (e->limit && (json_object_set_new(data, "limit", json_string(e->limit)) < 0 ||
                       json_object_set_new(data, "max", json_integer(e->max)) < 0)))) {
        json_decref(data);
        return NULL; /* out of memory: not the error without the data it names */
    }
    return rpc_error_line(id, e->code, e->message, data, len);
}

static char *method_line(const json_t *id, int with_id, const char *method, json_t *params,
                         size_t *len)
{
    json_t *m = envelope(id, with_id);
    if (!params)
        params = json_object();
    if (!m || !params || json_object_set_new(m, "method", json_string(method)) < 0 ||
        json_object_set_new(m, "params", params) < 0) {
        if (!m)
            json_decref(params);
        json_decref(m);
        return NULL;
    }
    return dump_line(m, len);
}

char *rpc_notification_line(const char *method, json_t *params, size_t *len)
{
    return method_line(NULL, 0, method, params, len);
}

char *rpc_request_line(const json_t *id, const char *method, json_t *params, size_t *len)
{
    return method_line(id, id != NULL, method, params, len);
}


int rpc_result_begin(struct buf *line, const json_t *id)
{
    size_t len = line->len;
    if (buf_puts(line, "{\"jsonrpc\":\"2.0\",\"id\":") < 0 ||
        (id ? rpc_buf_json(line, id) : buf_puts(line, "null")) < 0 ||
        buf_puts(line, ",\"result\":") < 0) {
        line->len = len;
        if (line->data)
            line->data[len] = '\0';
        return -1;
    }
    return 0;
}

int rpc_result_end(struct buf *line)
{
    return buf_puts(line, "}\n") < 0 ? -1 : 0;
}

char *rpc_result_line_text(const json_t *id, const char *result, size_t rlen, size_t *len)
{
    struct buf b = BUF_INIT;
    /* One allocation: the envelope around a result is short. */
    if (buf_reserve(&b, rlen + 64) < 0 || rpc_result_begin(&b, id) < 0 ||
        buf_append(&b, result, rlen) < 0 || rpc_result_end(&b) < 0) {
        buf_free(&b);
        return NULL;
    }
    return buf_detach(&b, len);
}

/* ---- reading params ---- */

int rpc_params_object(const json_t *params, const json_t **out, struct rpc_error *e)
{
    if (!params) {
        *out = NULL; /* jansson's getters and iterators take NULL as an empty object */
        return 0;
    }
    if (!json_is_object(params))
        return rpc_error_set(e, RPC_INVALID_PARAMS, "params",
                             "params: expected an object (named parameters)");
    *out = params;
    return 0;
}

static void field_name(char *buf, size_t len, const char *where, const char *key)
{
    snprintf(buf, len, "%s.%s", where, key);
}

int rpc_check_fields(const json_t *obj, const char *where, const char *const *known,
                     struct rpc_error *e)
{
    const char *key;
    json_t *v;

    json_object_foreach((json_t *)obj, key, v) {
        size_t i;
        for (i = 0; known[i] && strcmp(known[i], key) != 0; i++)
            ;
        if (!known[i]) {
            char field[RPC_FIELD_MAX], list[256];
            names_list(list, sizeof list, known);
            field_name(field, sizeof field, where, key);
            return rpc_error_set(e, RPC_INVALID_PARAMS, field, "%s: unknown field (%s)", field,
                                 known[0] ? list : "none expected");
        }
    }
    return 0;
}

/* Shared lookup: 0 with *v set, RPC_ABSENT, or -1 for a missing required field. The field's
 * name ("params.job") is formatted only for a message: a request that is right needs none. */
static int lookup(const json_t *obj, const char *where, const char *key, int optional,
                  json_t **v, struct rpc_error *e)
{
    *v = json_object_get(obj, key);
    if (!*v || json_is_null(*v)) {
        char field[RPC_FIELD_MAX];
        if (optional)
            return RPC_ABSENT;
        field_name(field, sizeof field, where, key);
        return rpc_error_set(e, RPC_INVALID_PARAMS, field, "%s: missing", field);
    }
    return 0;
}

/* -32602 "WHERE.KEY: <what>" for a field of the wrong kind; returns -1. */
static int wrong(struct rpc_error *e, const char *where, const char *key, const char *what)
{
    char field[RPC_FIELD_MAX];
    field_name(field, sizeof field, where, key);
    return rpc_error_set(e, RPC_INVALID_PARAMS, field, "%s: %s", field, what);
}

int rpc_get_string(const json_t *obj, const char *where, const char *key, int optional,
                   const char **out, struct rpc_error *e)
{
    json_t *v;
    int rc = lookup(obj, where, key, optional, &v, e);
    if (rc)
        return rc;
    if (!json_is_string(v))
        return wrong(e, where, key, "expected a string");
    if (json_string_length(v) == 0)
        return wrong(e, where, key, "must not be empty");
    *out = json_string_value(v);
    return 0;
}

int rpc_get_int(const json_t *obj, const char *where, const char *key, int optional,
                json_int_t min, json_int_t max, json_int_t *out, struct rpc_error *e)
{
    char field[RPC_FIELD_MAX];
    json_t *v;
    json_int_t x;
    int rc = lookup(obj, where, key, optional, &v, e);
    if (rc)
        return rc;
    if (!json_is_integer(v))
        return wrong(e, where, key, "expected an integer");
    x = json_integer_value(v);
    if (x < min || x > max) {
        field_name(field, sizeof field, where, key);
        return rpc_error_set(e, RPC_INVALID_PARAMS, field,
                             "%s: expected an integer %" JSON_INTEGER_FORMAT
                             "..%" JSON_INTEGER_FORMAT ", got %" JSON_INTEGER_FORMAT,
                             field, min, max, x);
    }
    *out = x;
    return 0;
}

int rpc_get_number(const json_t *obj, const char *where, const char *key, int optional,
                   double min, double max, double *out, struct rpc_error *e)
{
    char field[RPC_FIELD_MAX];
    json_t *v;
    double x;
    int rc = lookup(obj, where, key, optional, &v, e);
    if (rc)
        return rc;
    if (!json_is_number(v) || !isfinite(x = json_number_value(v)))
        return wrong(e, where, key, "expected a number");
    if (x < min || x > max) {
        field_name(field, sizeof field, where, key);
        return rpc_error_set(e, RPC_INVALID_PARAMS, field,
                             "%s: expected a number in [%g, %g], got %g", field, min, max, x);
    }
    *out = x;
    return 0;
}

int rpc_get_bool(const json_t *obj, const char *where, const char *key, int optional,
                 int *out, struct rpc_error *e)
{
    json_t *v;
    int rc = lookup(obj, where, key, optional, &v, e);
    if (rc)
        return rc;
    if (!json_is_boolean(v))
        return wrong(e, where, key, "expected true or false");
    *out = json_is_true(v);
    return 0;
}

int rpc_get_enum(const json_t *obj, const char *where, const char *key, int optional,
                 const char *const *names, int *out, struct rpc_error *e)
{
    char field[RPC_FIELD_MAX], list[256];
    const char *s;
    int i, rc = rpc_get_string(obj, where, key, optional, &s, e);
    if (rc)
        return rc;
    for (i = 0; names[i]; i++)
        if (!strcmp(names[i], s)) {
            *out = i;
            return 0;
        }
    names_list(list, sizeof list, names);
    field_name(field, sizeof field, where, key);
    return rpc_error_set(e, RPC_INVALID_PARAMS, field, "%s: unknown %s '%.64s' (%s)", field,
                         key, s, list);
}

int rpc_get_object(const json_t *obj, const char *where, const char *key, int optional,
                   const json_t **out, struct rpc_error *e)
{
    json_t *v;
    int rc = lookup(obj, where, key, optional, &v, e);
    if (rc)
        return rc;
    if (!json_is_object(v))
        return wrong(e, where, key, "expected an object");
    *out = v;
    return 0;
}

int rpc_get_job(const json_t *obj, const char *where, int optional, json_int_t *out,
                struct rpc_error *e)
{
    json_t *v;
    int rc = lookup(obj, where, "job", optional, &v, e);
    if (rc)
        return rc;
    if (!json_is_integer(v) || json_integer_value(v) < 1)
        return wrong(e, where, "job", "expected a job id (an integer >= 1)");
    *out = json_integer_value(v);
    return 0;
}
