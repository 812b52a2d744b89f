/* test_rpc.c: proto/rpc.c — line framing (over-long lines resync at the next LF), request
 * decoding (every shape error and its message, duplicate keys), line builders and the param
 * readers' messages; also replays the fuzzer's corpus (tests/fuzz/corpus_rpc). */
#include <criterion/criterion.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../proto/jobspec.h"
#include "../proto/rpc.h"

/* Feeds `in` in chunks of `chunk` bytes; collects lines as "L:<text>" and over-long events as
 * "TOO_LONG", joined by '|'. */
static void frame_all(const char *in, size_t chunk, size_t max_line, char *out, size_t outlen)
{
    struct rpc_framer f;
    size_t len = strlen(in), pos = 0, used = 0;
    out[0] = '\0';
    cr_assert_eq(rpc_framer_init(&f, max_line), 0);
    while (pos < len) {
        size_t n = len - pos < chunk ? len - pos : chunk, off = 0;
        while (off < n) {
            const char *line;
            size_t ll, consumed;
            int r = rpc_framer_next(&f, in + pos + off, n - off, &consumed, &line, &ll);
            cr_assert_geq(r, 0);
            cr_assert_leq(consumed, n - off);
            off += consumed;
            if (r == RPC_FRAME_LINE)
                used += (size_t)snprintf(out + used, outlen - used, "%sL:%.*s", used ? "|" : "",
                                         (int)ll, line);
            else if (r == RPC_FRAME_TOO_LONG)
                used += (size_t)snprintf(out + used, outlen - used, "%sTOO_LONG",
                                         used ? "|" : "");
            cr_assert(f.line.len <= max_line && f.line.cap <= max_line + 1, "buffer grew past the limit");
        }
        pos += n;
    }
    rpc_framer_free(&f);
}

static const struct {
    const char *in;
    size_t max_line;
    const char *expect;
} frame_cases[] = {
    {"abc\ndef\n", 16, "L:abc|L:def"},
    {"abc\r\n\n\r\ndef\n", 16, "L:abc|L:def"},            /* CR removed, blank lines skipped */
    {"abc", 16, ""},                                       /* no LF yet: nothing */
    {"0123456789\nok\n", 10, "L:0123456789|L:ok"},        /* exactly the limit is fine */
    {"0123456789X\nok\n", 10, "TOO_LONG|L:ok"},           /* one over: refused, then resync */
    {"0123456789XYZXYZXYZXYZXYZ\n{\"a\":1}\n", 10, "TOO_LONG|L:{\"a\":1}"},
    {"short\n0123456789ABCDEF\nshort2\n", 10, "L:short|TOO_LONG|L:short2"},
};

Test(rpc, framer_table)
{
    char out[512];
    for (size_t i = 0; i < sizeof frame_cases / sizeof frame_cases[0]; i++)
        for (size_t chunk = 1; chunk <= strlen(frame_cases[i].in); chunk++) {
            frame_all(frame_cases[i].in, chunk, frame_cases[i].max_line, out, sizeof out);
            cr_expect_str_eq(out, frame_cases[i].expect, "case %zu chunk %zu", i, chunk);
        }
}

Test(rpc, framer_oversized_line_reported_before_its_lf)
{
    struct rpc_framer f;
    const char *line;
    size_t ll, consumed;
    char big[100];
    memset(big, 'x', sizeof big);
    rpc_framer_init(&f, 10);
    cr_expect_eq(rpc_framer_next(&f, big, sizeof big, &consumed, &line, &ll),
                 RPC_FRAME_TOO_LONG);
    cr_expect_eq(consumed, sizeof big);
    /* the rest of the long line is dropped, the next one comes through */
    cr_expect_eq(rpc_framer_next(&f, "yyy\nnext\n", 9, &consumed, &line, &ll), RPC_FRAME_LINE);
    cr_expect_eq(ll, 4);
    cr_expect(!memcmp(line, "next", 4));
    rpc_framer_free(&f);
}

/* ---- decoding ---- */

static const struct {
    const char *line;
    int code;          /* 0 = decodes */
    const char *frag;  /* message fragment */
    const char *id;    /* expected id dumped as JSON, NULL = none */
} decode_cases[] = {
    {"{\"jsonrpc\":\"2.0\",\"id\":1,\"method\":\"job.get\",\"params\":{\"job\":3}}", 0, NULL, "1"},
    {"{\"jsonrpc\":\"2.0\",\"id\":\"a\",\"method\":\"x\",\"params\":[1]}", 0, NULL, "\"a\""},
    {"{\"jsonrpc\":\"2.0\",\"id\":null,\"method\":\"x\"}", 0, NULL, "null"},
    {"{\"jsonrpc\":\"2.0\",\"method\":\"x\"}", 0, NULL, NULL},
    {"{\"jsonrpc\":\"2.0\",", RPC_PARSE_ERROR, "parse error at line 1, column", NULL},
    {"not json", RPC_PARSE_ERROR, "parse error", NULL},
    {"{\"jsonrpc\":\"2.0\",\"id\":1,\"id\":2,\"method\":\"x\"}", RPC_PARSE_ERROR,
     "duplicate", NULL},
    {"{\"jsonrpc\":\"2.0\",\"id\":1,\"method\":\"x\",\"params\":{\"a\":1,\"a\":2}}",
     RPC_PARSE_ERROR, "duplicate", NULL},
    {"{\"jsonrpc\":\"2.0\",\"id\":1,\"method\":\"x\",\"params\":{\"s\":\"a\\u0000b\"}}",
     RPC_PARSE_ERROR, "parse error", NULL},
    {"[{\"jsonrpc\":\"2.0\",\"id\":1,\"method\":\"x\"}]", RPC_INVALID_REQUEST, "batch", NULL},
    {"42", RPC_INVALID_REQUEST, "request: expected a JSON object", NULL},
    {"{\"id\":1,\"method\":\"x\"}", RPC_INVALID_REQUEST, "request.jsonrpc: missing", "1"},
    {"{\"jsonrpc\":\"1.0\",\"id\":1,\"method\":\"x\"}", RPC_INVALID_REQUEST,
     "request.jsonrpc: expected \"2.0\"", "1"},
    {"{\"jsonrpc\":2.0,\"id\":1,\"method\":\"x\"}", RPC_INVALID_REQUEST, "request.jsonrpc", "1"},
    {"{\"jsonrpc\":\"2.0\",\"id\":1}", RPC_INVALID_REQUEST, "request.method: missing", "1"},
    {"{\"jsonrpc\":\"2.0\",\"id\":1,\"method\":7}", RPC_INVALID_REQUEST,
     "request.method: expected a string", "1"},
    {"{\"jsonrpc\":\"2.0\",\"id\":1,\"method\":\"x\",\"params\":3}", RPC_INVALID_REQUEST,
     "request.params: expected an object or an array", "1"},
    {"{\"jsonrpc\":\"2.0\",\"id\":1,\"method\":\"x\",\"params\":null}", RPC_INVALID_REQUEST,
     "request.params", "1"},
    {"{\"jsonrpc\":\"2.0\",\"id\":1.5,\"method\":\"x\"}", RPC_INVALID_REQUEST,
     "request.id: expected a string, an integer or null", NULL},
    {"{\"jsonrpc\":\"2.0\",\"id\":{},\"method\":\"x\"}", RPC_INVALID_REQUEST, "request.id", NULL},
    {"{\"jsonrpc\":\"2.0\",\"id\":true,\"method\":\"x\"}", RPC_INVALID_REQUEST, "request.id",
     NULL},
    {"{\"jsonrpc\":\"2.0\",\"id\":1,\"method\":\"x\",\"extra\":1}", RPC_INVALID_REQUEST,
     "request.extra: unknown member", "1"},
};

Test(rpc, decode_table)
{
    for (size_t i = 0; i < sizeof decode_cases / sizeof decode_cases[0]; i++) {
        struct rpc_request req;
        struct rpc_error e = {0};
        int rc = rpc_request_decode(decode_cases[i].line, strlen(decode_cases[i].line), &req,
                                    &e);
        if (decode_cases[i].code == 0) {
            cr_expect_eq(rc, 0, "case %zu: %s", i, e.message);
            cr_expect_not_null(req.method, "case %zu", i);
        } else {
            cr_expect_eq(rc, -1, "case %zu decoded", i);
            cr_expect_eq(e.code, decode_cases[i].code, "case %zu: code %d (%s)", i, e.code,
                         e.message);
            cr_expect(strstr(e.message, decode_cases[i].frag) != NULL, "case %zu: '%s'", i,
                      e.message);
        }
        if (decode_cases[i].id) {
            char *s = json_dumps(req.id, JSON_ENCODE_ANY);
            cr_expect(req.has_id, "case %zu", i);
            cr_expect_str_eq(s ? s : "(none)", decode_cases[i].id, "case %zu", i);
            free(s);
        } else {
            cr_expect_null(req.id, "case %zu", i);
        }
        rpc_request_free(&req);
    }
}

Test(rpc, oversized_line_then_good_request_on_one_stream)
{
    struct rpc_framer f;
    char stream[4096];
    const char *good = "{\"jsonrpc\":\"2.0\",\"id\":9,\"method\":\"server.info\"}\n";
    size_t n = 0, off = 0;
    int too_long = 0, good_seen = 0;

    memset(stream, ' ', 3000);
    memcpy(stream, "{\"jsonrpc\":\"2.0\",\"id\":1,\"method\":\"x\",\"params\":{\"pad\":\"", 55);
    n = 3000;
    stream[n++] = '\n';
    memcpy(stream + n, good, strlen(good));
    n += strlen(good);
    rpc_framer_init(&f, 1024);
    while (off < n) {
        const char *line;
        size_t ll, consumed;
        int r = rpc_framer_next(&f, stream + off, n - off, &consumed, &line, &ll);
        off += consumed;
        if (r == RPC_FRAME_TOO_LONG) {
            char *err = rpc_error_line(NULL, RPC_LIMIT_EXCEEDED, "request line exceeds 1024 "
                                       "bytes", NULL, NULL);
            cr_expect(strstr(err, "\"id\":null") && strstr(err, "-32002"), "%s", err);
            free(err);
            too_long++;
        } else if (r == RPC_FRAME_LINE) {
            struct rpc_request req;
            struct rpc_error e;
            cr_assert_eq(rpc_request_decode(line, ll, &req, &e), 0, "%s", e.message);
            cr_expect_str_eq(req.method, "server.info");
            cr_expect_eq(json_integer_value(req.id), 9);
            rpc_request_free(&req);
            good_seen++;
        }
    }
    cr_expect_eq(too_long, 1);
    cr_expect_eq(good_seen, 1);
    rpc_framer_free(&f);
}

/* ---- builders ---- */

Test(rpc, builders_emit_one_line)
{
    json_t *id = json_integer(4);
    size_t len;
    char *s = rpc_result_line(id, json_pack("{s:s}", "t", "a\nb"), &len);
    cr_expect_str_eq(s, "{\"jsonrpc\":\"2.0\",\"id\":4,\"result\":{\"t\":\"a\\nb\"}}\n");
    cr_expect_eq(len, strlen(s));
    free(s);
    s = rpc_error_line(NULL, RPC_METHOD_NOT_FOUND, "method 'x': unknown method", NULL, NULL);
    cr_expect_str_eq(s, "{\"jsonrpc\":\"2.0\",\"id\":null,\"error\":{\"code\":-32601,"
                        "\"message\":\"method 'x': unknown method\"}}\n");
    free(s);
    struct rpc_error e;
    rpc_error_set(&e, RPC_INVALID_PARAMS, "params.seed", "params.seed: expected an integer");
    s = rpc_error_line_from(id, &e, NULL);
    cr_expect(strstr(s, "\"data\":{\"field\":\"params.seed\"}") != NULL, "%s", s);
    free(s);
    s = rpc_notification_line("job.done", json_pack("{s:i}", "job", 1), NULL);
    cr_expect_str_eq(s, "{\"jsonrpc\":\"2.0\",\"method\":\"job.done\",\"params\":{\"job\":1}}\n");
    free(s);
    s = rpc_request_line(id, "server.info", NULL, NULL);
    cr_expect_str_eq(s, "{\"jsonrpc\":\"2.0\",\"id\":4,\"method\":\"server.info\","
                        "\"params\":{}}\n");
    free(s);
    json_decref(id);
}

/* ---- param readers ---- */

static const char *const presets[] = {"fast", "medium", "slow", NULL};
static const char *const known[] = {"seed", "preset", "name", "n", "x", "b", "o", "job", NULL};

static const struct {
    const char *params;
    const char *frag; /* NULL: every reader succeeds */
} reader_cases[] = {
    {"{\"seed\":3,\"preset\":\"slow\",\"name\":\"a\",\"x\":0.5,\"b\":true,\"o\":{},\"job\":2}",
     NULL},
    {"{\"seed\":\"3\"}", "params.seed: expected an integer"},
    {"{\"seed\":3.5}", "params.seed: expected an integer"},
    {"{\"seed\":-1}", "params.seed: expected an integer 0..100, got -1"},
    {"{\"preset\":\"quick\"}", "params.preset: unknown preset 'quick' (fast, medium, slow)"},
    {"{\"preset\":3}", "params.preset: expected a string"},
    {"{\"name\":\"\"}", "params.name: must not be empty"},
    {"{\"x\":\"a\"}", "params.x: expected a number"},
    {"{\"x\":7}", "params.x: expected a number in [0, 1], got 7"},
    {"{\"b\":1}", "params.b: expected true or false"},
    {"{\"o\":[]}", "params.o: expected an object"},
    {"{\"job\":0}", "params.job: expected a job id"},
    {"{\"verbose\":true}", "params.verbose: unknown field (seed, preset, name, n, x, b, o, job)"},
};

Test(rpc, readers_table)
{
    for (size_t i = 0; i < sizeof reader_cases / sizeof reader_cases[0]; i++) {
        json_t *p = json_loads(reader_cases[i].params, 0, NULL);
        struct rpc_error e = {0};
        json_int_t seed = 0, job = 0;
        const char *name = NULL;
        const json_t *o = NULL;
        double x = 0;
        int preset = 0, b = 0;
        int failed = rpc_check_fields(p, "params", known, &e) < 0 ||
                     rpc_get_int(p, "params", "seed", RPC_OPTIONAL, 0, 100, &seed, &e) < 0 ||
                     rpc_get_enum(p, "params", "preset", RPC_OPTIONAL, presets, &preset, &e) < 0 ||
                     rpc_get_string(p, "params", "name", RPC_OPTIONAL, &name, &e) < 0 ||
                     rpc_get_number(p, "params", "x", RPC_OPTIONAL, 0, 1, &x, &e) < 0 ||
                     rpc_get_bool(p, "params", "b", RPC_OPTIONAL, &b, &e) < 0 ||
                     rpc_get_object(p, "params", "o", RPC_OPTIONAL, &o, &e) < 0 ||
                     rpc_get_job(p, "params", RPC_OPTIONAL, &job, &e) < 0;
        if (!reader_cases[i].frag) {
            cr_expect(!failed, "case %zu: %s", i, e.message);
            cr_expect_eq(seed, 3);
            cr_expect_eq(preset, 2);
            cr_expect_eq(b, 1);
            cr_expect_eq(job, 2);
        } else {
            cr_expect(failed, "case %zu passed", i);
            cr_expect_eq(e.code, RPC_INVALID_PARAMS, "case %zu", i);
            cr_expect(strstr(e.message, reader_cases[i].frag) != NULL, "case %zu: '%s'", i,
                      e.message);
        }
        json_decref(p);
    }
}

Test(rpc, required_missing_and_null_is_absent)
{
    json_t *p = json_pack("{s:n}", "seed");
    struct rpc_error e;
    json_int_t v = 42;
    cr_expect_eq(rpc_get_int(p, "params", "seed", RPC_OPTIONAL, 0, 9, &v, &e), RPC_ABSENT);
    cr_expect_eq(v, 42);
    cr_expect_eq(rpc_get_job(p, "params", RPC_REQUIRED, &v, &e), -1);
    cr_expect_str_eq(e.message, "params.job: missing");
    cr_expect_str_eq(e.field, "params.job");
    json_decref(p);
    const json_t *o;
    cr_expect_eq(rpc_params_object(NULL, &o, &e), 0);
    json_t *arr = json_array();
    cr_expect_eq(rpc_params_object(arr, &o, &e), -1);
    cr_expect_str_eq(e.message, "params: expected an object (named parameters)");
    json_decref(arr);
}

Test(rpc, every_code_has_a_name)
{
    static const int codes[] = {RPC_PARSE_ERROR, RPC_INVALID_REQUEST, RPC_METHOD_NOT_FOUND,
                                RPC_INVALID_PARAMS, RPC_INTERNAL_ERROR, RPC_UNAUTHORIZED,
                                RPC_LIMIT_EXCEEDED, RPC_JOB_NOT_FOUND, RPC_UNKNOWN_ADAPTER,
                                RPC_INVALID_GEOMETRY, RPC_SHUTTING_DOWN, RPC_JOB_STATE};
    for (size_t i = 0; i < sizeof codes / sizeof codes[0]; i++)
        cr_expect_str_neq(rpc_code_name(codes[i]), "unknown error", "%d", codes[i]);
    cr_expect_str_eq(rpc_code_name(1), "unknown error");
}

/* ---- the fuzzer's corpus: every input must go through without a crash or a leak ---- */

/* The fuzz target's body, compiled here without libFuzzer: its LLVMFuzzerTestOneInput is
 * just an unused function in this binary. */
#include "fuzz/fuzz_rpc.c"
#include "support/corpus.h"

Test(rpc, fuzz_corpus_replays)
{
    cr_expect_gt(corpus_replay("tests/fuzz/corpus_rpc", fuzz_rpc_one), 0);
}

/* A connection that once sent a large line must not keep a buffer of its size. */
Test(rpc, framer_gives_back_a_large_buffer)
{
    struct rpc_framer f;
    size_t big = 1u << 20, consumed, ll;
    char *data = malloc(big + 1);
    const char *line;
    cr_assert_not_null(data);
    memset(data, 'x', big);
    data[big] = '\n';
    cr_assert_eq(rpc_framer_init(&f, 4u << 20), 0);
    /* In two reads, so the framer has to hold the first half. */
    cr_assert_eq(rpc_framer_next(&f, data, big / 2, &consumed, &line, &ll), RPC_FRAME_NEED_MORE);
    cr_assert_eq(rpc_framer_next(&f, data + big / 2, big / 2 + 1, &consumed, &line, &ll),
                 RPC_FRAME_LINE);
    cr_assert_eq(ll, big);
    cr_assert_geq(f.line.cap, big);
    /* The next (partial) line starts: the 1 MiB buffer is given back. */
    cr_assert_eq(rpc_framer_next(&f, "{\"a\":", 5, &consumed, &line, &ll), RPC_FRAME_NEED_MORE);
    cr_expect_leq(f.line.cap, 65536, "the framer still holds %zu bytes", f.line.cap);
    cr_assert_eq(rpc_framer_next(&f, "1}\n", 3, &consumed, &line, &ll), RPC_FRAME_LINE);
    cr_expect_eq(ll, 7);
    cr_expect_eq(memcmp(line, "{\"a\":1}", 7), 0);
    /* After an over-long line too. */
    rpc_framer_free(&f);
    cr_assert_eq(rpc_framer_init(&f, 1u << 19), 0);
    cr_assert_eq(rpc_framer_next(&f, data, big / 4, &consumed, &line, &ll), RPC_FRAME_NEED_MORE);
    cr_assert_eq(rpc_framer_next(&f, data, big, &consumed, &line, &ll), RPC_FRAME_TOO_LONG);
    cr_assert_eq(rpc_framer_next(&f, "\n", 1, &consumed, &line, &ll), RPC_FRAME_NEED_MORE);
    cr_expect_leq(f.line.cap, 65536, "the framer still holds %zu bytes", f.line.cap);
    rpc_framer_free(&f);
    free(data);
}

/* A cached, already serialized result makes the same line as the result itself. */
Test(rpc, result_line_from_text_is_the_same_line)
{
    static const char *const ids[] = {"7", "\"abc\"", "null"};
    for (size_t i = 0; i < sizeof ids / sizeof ids[0]; i++) {
        json_t *id = json_loads(ids[i], JSON_DECODE_ANY, NULL);
        json_t *res = json_pack("{s:i, s:[s, n], s:{s:f}}", "job", 3, "list", "x", "o", "v", 0.5);
        char *text = json_dumps(res, JSON_COMPACT);
        size_t n1, n2;
        char *a = rpc_result_line(id, res, &n1);
        char *b = rpc_result_line_text(id, text, strlen(text), &n2);
        cr_assert_not_null(a);
        cr_assert_not_null(b);
        cr_expect_eq(n1, n2);
        cr_expect_str_eq(a, b);
        free(a);
        free(b);
        free(text);
        json_decref(id);
    }
}

/* The names a refusal lists: separated by ", ", and a list too long for its buffer cut short
 * but terminated, never run past the end. */
Test(rpc, list_of_names_is_bounded)
{
    static const char *const names[] = {"geo", "step", "brep", "in2d"};
    char big[64] = "", small[8] = "";
    size_t nb = 0, ns = 0;
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        rpc_list_add(big, sizeof big, &nb, names[i]);
        rpc_list_add(small, sizeof small, &ns, names[i]);
    }
    cr_expect_str_eq(big, "geo, step, brep, in2d");
    cr_expect_str_eq(small, "geo, st");
}

/* A refusal quoting a user's name that does not fit its message is cut: never inside a UTF-8
 * character, or jansson could not encode the answer and the client would get nothing. The
 * same for a message passed in from elsewhere (a mesher's reason with a file's raw bytes). */
Test(rpc, a_message_cut_inside_a_character_is_still_answered)
{
    struct rpc_error e = {0};
    char name[2 * RPC_MESSAGE_MAX + 1];
    for (size_t i = 0; i + 1 < sizeof name; i += 2)
        memcpy(name + i, "\xC3\xA9", 2);
    name[sizeof name - 1] = '\0';
    for (int shift = 0; shift < 2; shift++) {
        /* both parities of the cut */
        rpc_error_set(&e, RPC_INVALID_PARAMS, name + shift, "%.*sparams: unknown field \"%s\"",
                      shift, "x", name);
        char *line = rpc_error_line_from(NULL, &e, NULL);
        cr_assert_not_null(line, "cut at parity %d", shift);
        json_t *j = json_loads(line, 0, NULL);
        cr_assert_not_null(j);
        cr_expect_eq(json_integer_value(json_object_get(json_object_get(j, "error"), "code")),
                     RPC_INVALID_PARAMS);
        json_decref(j);
        free(line);
    }
    char *line = rpc_error_line(NULL, RPC_INTERNAL_ERROR, "mesher said \xFF\xFE here", NULL, NULL);
    cr_assert_not_null(line);
    cr_expect(strstr(line, "mesher said ?? here") != NULL, "%s", line);
    free(line);
}

/* rpc_request_decode reads the common request without jansson's parser (proto/rpc.c): for
 * every line, what it decodes must be what json_loadb makes of it, member for member and in
 * the same order, and a line jansson refuses must get jansson's parse error. Compared over
 * requests of the common shape and every one-byte change of them. */
static void decode_same_as_jansson(const char *line, size_t len)
{
    struct rpc_request req;
    struct rpc_error e = {0};
    json_error_t je;
    json_t *ref = json_loadb(line, len, JSON_REJECT_DUPLICATES | JSON_DECODE_ANY, &je);
    int rc = rpc_request_decode(line, len, &req, &e);
    if (!ref) {
        char msg[RPC_MESSAGE_MAX];
        snprintf(msg, sizeof msg, "parse error at line %d, column %d: %s", je.line, je.column,
                 je.text);
        cr_assert_eq(rc, -1, "decoded what jansson refuses: %.*s", (int)len, line);
        cr_assert_eq(e.code, RPC_PARSE_ERROR, "%.*s: %s", (int)len, line, e.message);
        cr_assert_str_eq(e.message, msg, "%.*s", (int)len, line);
        cr_assert_null(req.root);
    } else {
        char *a = json_dumps(ref, JSON_COMPACT | JSON_ENCODE_ANY);
        char *b = req.root ? json_dumps(req.root, JSON_COMPACT | JSON_ENCODE_ANY) : NULL;
        cr_assert_not_null(b, "refused what jansson reads: %.*s (%s)", (int)len, line,
                           e.message);
        cr_assert_str_eq(b, a, "%.*s", (int)len, line);
        free(a);
        free(b);
        json_decref(ref);
    }
    rpc_request_free(&req);
}

Test(rpc, decode_reads_every_line_as_jansson_does)
{
    static const char *const lines[] = {
        "{\"jsonrpc\":\"2.0\",\"id\":7,\"method\":\"job.get\",\"params\":{\"job\":3}}",
        "{\"jsonrpc\": \"2.0\", \"id\": \"a-b\", \"method\": \"job.list\", \"params\": "
        "{\"project\": \"p1\", \"state\": \"running\", \"limit\": 10}}",
        " {\"method\":\"x\",\"params\":{},\"id\":-12,\"jsonrpc\":\"2.0\"}\t",
        "{\"jsonrpc\":\"2.0\",\"id\":null,\"method\":\"job.watch\",\"params\":{\"a\":true,"
        "\"b\":false,\"c\":null,\"\":0}}",
        "{\"jsonrpc\":\"2.0\",\"id\":123456789012345678,\"method\":\"m\"}",
        "{\"id\":9223372036854775807,\"jsonrpc\":\"2.0\",\"method\":\"m\"}",
        "{}",
        "{\"params\":{\"x\":{\"y\":1}},\"id\":1}",
    };
    static const char alphabet[] = "\"\\{}[],: \t0123-.eE+xtfn\x80\x7f\x01";
    for (size_t i = 0; i < sizeof lines / sizeof lines[0]; i++) {
        const char *l = lines[i];
        size_t n = strlen(l);
        char buf[512];
        decode_same_as_jansson(l, n);
        for (size_t pos = 0; pos <= n; pos++) {
            if (pos < n) { /* deleted */
                memcpy(buf, l, pos);
                memcpy(buf + pos, l + pos + 1, n - pos - 1);
                decode_same_as_jansson(buf, n - 1);
            }
            for (size_t k = 0; k < sizeof alphabet; k++) { /* the NUL too */
                if (pos < n) { /* replaced */
                    memcpy(buf, l, n);
                    buf[pos] = alphabet[k];
                    decode_same_as_jansson(buf, n);
                }
                memcpy(buf, l, pos); /* inserted */
                buf[pos] = alphabet[k];
                memcpy(buf + pos + 1, l + pos, n - pos);
                decode_same_as_jansson(buf, n + 1);
            }
        }
    }
}

/* An error line is written as text when its message needs no escaping (proto/rpc.c): the
 * same bytes as the line built of jansson objects, whatever the id, message and data. */
Test(rpc, error_line_is_what_jansson_writes)
{
    static const char *const ids[] = {NULL, "7", "-3", "\"abc\"", "\"a\\\"b\"", "null"};
    static const char *const messages[] = {
        "method 'x': unknown method", "", "a \"quoted\" one", "back\\slash", "tab\there",
        "na\xc3\xafve", "ctl\x01", "/slash/",
        "a long one: xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx"
        "xxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxxx"};
    static const char *const datas[] = {NULL, "{\"field\":\"params.job\"}",
                                        "{\"limit\":\"max_line\",\"max\":1024,\"size\":7}"};
    for (size_t i = 0; i < sizeof ids / sizeof ids[0]; i++)
        for (size_t k = 0; k < sizeof messages / sizeof messages[0]; k++)
            for (size_t d = 0; d < sizeof datas / sizeof datas[0]; d++) {
                json_t *id = ids[i] ? json_loads(ids[i], JSON_DECODE_ANY, NULL) : NULL;
                json_t *data = datas[d] ? json_loads(datas[d], 0, NULL) : NULL;
                json_t *ref = json_pack("{s:s, s:O?, s:{s:i, s:s}}", "jsonrpc", "2.0", "id", id,
                                        "error", "code", RPC_INVALID_PARAMS - (int)k, "message",
                                        messages[k]);
                size_t n = 0;
                char *want, *got;
                cr_assert_not_null(ref);
                if (data)
                    json_object_set(json_object_get(ref, "error"), "data", data);
                want = json_dumps(ref, JSON_COMPACT);
                got = rpc_error_line(id, RPC_INVALID_PARAMS - (int)k, messages[k],
                                     json_incref(data), &n);
                cr_assert_not_null(got);
                cr_expect_eq(n, strlen(want) + 1);
                cr_expect(n > 0 && got[n - 1] == '\n');
                cr_expect(!strncmp(got, want, strlen(want)), "%s\nagainst\n%s", got, want);
                free(want);
                free(got);
                json_decref(ref);
                json_decref(data);
                json_decref(id);
            }
}
