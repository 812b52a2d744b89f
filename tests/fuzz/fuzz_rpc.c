/* fuzz_rpc.c: libFuzzer target over what a client can send the daemon — line framing,
 * request decoding and job.submit validation (proto/), against a fixed small adapter space.
 *
 * Besides crashes and sanitizer reports it checks the promises the daemon relies on: every
 * failure has a code and a message and can be answered, and every accepted spec is one the
 * GA accepts too. tests/test_rpc.c replays tests/fuzz/corpus_rpc through fuzz_rpc_one(). */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <jansson.h>

#include "../../ga/ga.h"
#include "../../proto/jobspec.h"
#include "../../proto/rpc.h"
#include "../support/adapters_fixture.h"


static json_t *adapters;

static void check_answerable(const json_t *id, const struct rpc_error *e)
{
    char *line;
    if (e->code == 0 || e->message[0] == '\0')
        abort(); /* every failure must say something */
    line = rpc_error_line_from(id, e, NULL);
    if (!line || strchr(line, '\n') != line + strlen(line) - 1)
        abort(); /* an answer is exactly one line */
    free(line);
}

static void check_spec(const struct jobspec *js)
{
    struct ga_var vars[JOBSPEC_MAX_VARIABLES];
    double values[JOBSPEC_MAX_VARIABLES];
    struct ga_config cfg;
    struct ga_space space;
    struct ga *ga;
    size_t n;
    char err[256];
    json_t *params;
    char *line;

    if (jobspec_ga_space(js->spec, vars, JOBSPEC_MAX_VARIABLES, &n) < 0 ||
        jobspec_ga_config(js->spec, &cfg) < 0)
        abort();
    space.vars = vars;
    space.nvars = n;
    ga = ga_new(&space, &cfg, 1, err, sizeof err);
    if (!ga) {
        fprintf(stderr, "accepted spec refused by the GA: %s\n", err);
        abort();
    }
    ga_free(ga);
    if (jobspec_default_values(js->spec, values) >= 0) {
        if (!(params = jobspec_params(js->spec, values)))
            abort();
        json_decref(params);
    }
    line = rpc_result_line(NULL, json_incref(js->spec), NULL);
    if (!line)
        abort(); /* the spec must be encodable as is */
    free(line);
}

/* rpc_request_decode reads the common request shape without jansson's parser (proto/rpc.c):
 * what it decodes must be jansson's tree, member for member and in order, and what jansson
 * refuses it must refuse. */
static void check_same_as_jansson(const char *line, size_t len, const struct rpc_request *req)
{
    json_t *ref = json_loadb(line, len, JSON_REJECT_DUPLICATES | JSON_DECODE_ANY, NULL);
    char *a, *b;
    if (!ref != !req->root)
        abort();
    if (!ref)
        return;
    a = json_dumps(ref, JSON_COMPACT | JSON_ENCODE_ANY);
    b = json_dumps(req->root, JSON_COMPACT | JSON_ENCODE_ANY);
    if (!a || !b || strcmp(a, b))
        abort();
    free(a);
    free(b);
    json_decref(ref);
}

static void handle_line(const char *line, size_t len)
{
    static const char *const dirs[] = {"/nonexistent-meshtune-fuzz", "/proc/self/../"};
    struct jobspec_limits lim = {4096, dirs, 2};
    struct rpc_request req;
    struct rpc_error e = {0};
    struct jobspec js;

    int rc = rpc_request_decode(line, len, &req, &e);
    check_same_as_jansson(line, len, &req);
    if (rc < 0) {
        check_answerable(req.id, &e);
        rpc_request_free(&req);
        return;
    }
    memset(&e, 0, sizeof e);
    /* Every params object goes through job.submit validation, whatever the method. */
    if (jobspec_validate(req.params, adapters, &lim, &js, &e) < 0) {
        check_answerable(req.id, &e);
    } else {
        check_spec(&js);
        jobspec_free(&js);
    }
    rpc_request_free(&req);
}

int fuzz_rpc_one(const uint8_t *data, size_t size)
{
    struct rpc_framer f;
    size_t chunk, off = 0;

    if (!adapters && !(adapters = json_loads(test_adapters_json, 0, NULL)))
        abort();
    if (size < 1)
        return 0;
    /* The first byte picks the read size, so split reads are fuzzed as well. */
    chunk = (size_t)data[0] % 64 + 1;
    data++;
    size--;
    if (rpc_framer_init(&f, 2048) < 0)
        return 0;
    while (off < size) {
        size_t n = size - off < chunk ? size - off : chunk, used = 0;
        while (used < n) {
            const char *line;
            size_t ll, consumed;
            int r = rpc_framer_next(&f, (const char *)data + off + used, n - used, &consumed,
                                    &line, &ll);
            if (r < 0 || consumed > n - used || (r == RPC_FRAME_LINE && ll > f.max_line))
                abort();
            used += consumed;
            if (r == RPC_FRAME_LINE)
                handle_line(line, ll);
        }
        off += n;
    }
    rpc_framer_free(&f);
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    return fuzz_rpc_one(data, size);
}
