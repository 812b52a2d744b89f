/* rpc.h: the JSON-RPC 2.0 line protocol of proto/PROTOCOL.md as pure functions — a bounded line
 * framer, request decoding, response/notification builders and parameter readers that write
 * the precise -32602 messages users see.
 *
 * No sockets, no libuv, no SQLite: the daemon's connections and the client feed bytes in and
 * send the lines these functions build. Every function is reentrant.
 */
#ifndef PROTO_RPC_H
#define PROTO_RPC_H

#include <stddef.h>

#include <jansson.h>

#include "../util/buf.h"

/* Error codes (PROTOCOL.md, "Errors"). */
enum rpc_code {
    RPC_PARSE_ERROR = -32700,
    RPC_INVALID_REQUEST = -32600,
    RPC_METHOD_NOT_FOUND = -32601,
    RPC_INVALID_PARAMS = -32602,
    RPC_INTERNAL_ERROR = -32603,
    RPC_UNAUTHORIZED = -32001,
    RPC_LIMIT_EXCEEDED = -32002,
    RPC_JOB_NOT_FOUND = -32003,
    RPC_UNKNOWN_ADAPTER = -32004,
    RPC_INVALID_GEOMETRY = -32005,
    RPC_SHUTTING_DOWN = -32006,
    RPC_JOB_STATE = -32007
};

/* A static name for a code ("invalid params"), "unknown error" for others. */
const char *rpc_code_name(int code);

#define RPC_MESSAGE_MAX 512
#define RPC_FIELD_MAX 160

/* An error to answer with: code, a message naming the field, and the field's dotted path
 * ("params.ga.preset"; empty when the error is not about one field). */
struct rpc_error {
    int code;
    char message[RPC_MESSAGE_MAX];
    char field[RPC_FIELD_MAX];
    const char *limit; /* RPC_LIMIT_EXCEEDED: the limit's config name (static), else NULL */
    long long max;     /* ... and its value */
};

/* Sets *e (printf-style message); `field` may be NULL. Returns -1 so callers can write
 * `return rpc_error_set(e, ...)`. e may be NULL (then nothing is written). */
int rpc_error_set(struct rpc_error *e, int code, const char *field, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

/* rpc_error_set for RPC_LIMIT_EXCEEDED: the answer's data also names the limit (its config
 * name, a static string) and its value, as proto/PROTOCOL.md promises for every -32002. */
int rpc_error_limit(struct rpc_error *e, const char *field, const char *limit, long long max,
                    const char *fmt, ...) __attribute__((format(printf, 5, 6)));

/* snprintf for field paths, where cutting a very long path short is intended (the message
 * stays readable); a function of its own so the compiler's truncation warning does not fire
 * on every "%s.name". */
void rpc_field_path(char *buf, size_t len, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* Appends `name` to the list of names in buf ("geo, step, brep"), *used its length so far
 * (start at 0 with buf[0] = '\0'). A list that no longer fits stops growing, cut short but
 * terminated: it is for a message. */
void rpc_list_add(char *buf, size_t len, size_t *used, const char *name);

/* ---- line framing ---- */

/* Splits a byte stream into LF-terminated lines of at most max_line bytes (the LF not
 * counted; a CR before it is removed). Blank lines are skipped. Memory stays at most
 * max_line + 1 bytes whatever the peer sends. */
struct rpc_framer {
    struct buf line;  /* owned: the partial line so far (at most max_line bytes) */
    int returned;     /* `line` holds the line returned last: emptied at the next call */
    size_t max_line;
    int discarding;   /* inside an over-long line: dropping bytes up to the next LF */
};

enum rpc_frame {
    RPC_FRAME_NEED_MORE = 0, /* every byte given was consumed; feed more */
    RPC_FRAME_LINE = 1,      /* a complete line is in *line / *linelen */
    RPC_FRAME_TOO_LONG = 2   /* a line passed max_line: answer it (RPC_LIMIT_EXCEEDED, id
                              * null) now; its remaining bytes are dropped up to the next LF,
                              * after which lines are returned normally again */
};

/* Returns 0 or -1 (out of memory). max_line >= 1. */
int rpc_framer_init(struct rpc_framer *f, size_t max_line);
void rpc_framer_free(struct rpc_framer *f);

/* A buffer past this size is given back once the line that needed it is done. */
#define RPC_FRAMER_KEEP 65536
/* Gives back a buffer grown for a large line once no partial line is held; rpc_framer_next
 * does it on entry, callers may after a read. A line returned earlier is invalid afterwards. */
void rpc_framer_shrink(struct rpc_framer *f);

/* Consumes bytes of data[0..len) up to the first event and reports how many in *consumed;
 * call again with the rest until it returns RPC_FRAME_NEED_MORE. For RPC_FRAME_LINE, *line
 * (NUL-terminated, LF and trailing CR removed) is borrowed: valid until the next call on f
 * and, when the line lay wholly inside `data`, only while `data` is — it may point into it
 * (the line is then not NUL-terminated: use *linelen). Returns -1 on out of memory. */
int rpc_framer_next(struct rpc_framer *f, const char *data, size_t len, size_t *consumed,
                    const char **line, size_t *linelen);

/* ---- requests ---- */

struct rpc_request {
    json_t *root;       /* owned: the decoded message (NULL after a parse error) */
    const char *method; /* borrowed from root */
    json_t *params;     /* borrowed from root; NULL when absent */
    json_t *id;         /* borrowed from root; NULL when absent (a notification) or unusable */
    int has_id;         /* the request carried a valid "id" member (possibly null) */
};

/* Decodes one line as a request, rejecting duplicate keys. Returns 0, or -1 with *e set to
 * RPC_PARSE_ERROR (message with jansson's line and column) or RPC_INVALID_REQUEST (the shape
 * rule that failed). On failure req->id is still set when the request's id was readable, so
 * the error can echo it. Always call rpc_request_free afterwards. */
int rpc_request_decode(const char *line, size_t len, struct rpc_request *req,
                       struct rpc_error *e);
void rpc_request_free(struct rpc_request *req);

/* ---- building lines ---- */

/* Each returns a new malloc'd line (compact JSON + "\n", NUL-terminated; length in *len, len
 * may be NULL) or NULL when out of memory or when a value cannot be encoded (NaN). `id`
 * (borrowed) NULL means null. `result`, `params` and `data` are stolen (NULL allowed: result
 * and params become {}, data is left out). */
char *rpc_result_line(const json_t *id, json_t *result, size_t *len);
char *rpc_error_line(const json_t *id, int code, const char *message, json_t *data,
                     size_t *len);
/* As rpc_result_line with the result already serialized (`result`, `rlen` bytes of compact
 * JSON, borrowed; the caller vouches for it): for answers made from a cache. */
char *rpc_result_line_text(const json_t *id, const char *result, size_t rlen, size_t *len);
/* A result serialized straight into its line: rpc_result_begin appends
 * {"jsonrpc":"2.0","id":ID,"result": to `line` (id borrowed, NULL: null), the caller appends
 * the result's compact JSON, rpc_result_end closes the line ("}\n"). The line is then what
 * rpc_result_line makes of the same result. 0, or -1 when out of memory (`line` as it was, for
 * rpc_result_begin). */
int rpc_result_begin(struct buf *line, const json_t *id);
int rpc_result_end(struct buf *line);
/* Appends `v` (borrowed) as compact JSON text, as json_dumps writes it, without a string of
 * its own. 0, or -1 when out of memory or v cannot be encoded. */
int rpc_buf_json(struct buf *out, const json_t *v);
/* From an rpc_error: data is {"field": e->field} when e->field is set. */
char *rpc_error_line_from(const json_t *id, const struct rpc_error *e, size_t *len);
char *rpc_notification_line(const char *method, json_t *params, size_t *len);
/* A request (for the client); id NULL makes a notification. */
char *rpc_request_line(const json_t *id, const char *method, json_t *params, size_t *len);

/* ---- reading params ----
 *
 * Each reader looks up `key` in the object `obj`, names it `where.key` in messages (where is
 * "params", "params.ga.overrides", ...) and returns 0 with the value stored, RPC_ABSENT when
 * the field is optional and missing or null (the output is left untouched), or -1 with *e set
 * to RPC_INVALID_PARAMS. */

#define RPC_ABSENT 1
enum { RPC_REQUIRED = 0, RPC_OPTIONAL = 1 };

/* params itself: an array is refused with "params: expected an object (named parameters)".
 * *out is borrowed; absent params give *out = NULL, which every reader here (and jansson's
 * getters) treats as an empty object. */
int rpc_params_object(const json_t *params, const json_t **out, struct rpc_error *e);

/* Refuses any key of obj not in the NULL-terminated list `known`:
 * "params.verbose: unknown field (job, mesh)". */
int rpc_check_fields(const json_t *obj, const char *where, const char *const *known,
                     struct rpc_error *e);

/* *out borrowed from obj. An empty string is refused. */
int rpc_get_string(const json_t *obj, const char *where, const char *key, int optional,
                   const char **out, struct rpc_error *e);
/* An integer (no fraction, no exponent form that jansson reads as real) in [min, max]. */
int rpc_get_int(const json_t *obj, const char *where, const char *key, int optional,
                json_int_t min, json_int_t max, json_int_t *out, struct rpc_error *e);
/* A finite number (integer or real) in [min, max]. */
int rpc_get_number(const json_t *obj, const char *where, const char *key, int optional,
                   double min, double max, double *out, struct rpc_error *e);
int rpc_get_bool(const json_t *obj, const char *where, const char *key, int optional,
                 int *out, struct rpc_error *e);
/* A string from the NULL-terminated list `names`, *out its index:
 * "params.ga.preset: unknown preset 'quick' (fast, medium, slow)". */
int rpc_get_enum(const json_t *obj, const char *where, const char *key, int optional,
                 const char *const *names, int *out, struct rpc_error *e);
/* An object (borrowed). */
int rpc_get_object(const json_t *obj, const char *where, const char *key, int optional,
                   const json_t **out, struct rpc_error *e);
/* A job id: an integer >= 1. */
int rpc_get_job(const json_t *obj, const char *where, int optional, json_int_t *out,
                struct rpc_error *e);

#endif
