#!/usr/bin/env python3
"""params_test.py: every method of the daemon against thousands of broken or hostile params.

The libFuzzer target (tests/fuzz/fuzz_rpc.c) covers request decoding and job.submit's
validation inside one process; this suite covers every other method handler of a running
daemon with real Gmsh workers and a real store: params of the wrong type, out of range, of
another method, deeply nested, of long or odd strings, ids of jobs that exist and of jobs that
do not, evaluations past the end (three seeded runs, PARAMS_SEED=1,2,3 by default). Each
request must get one well-formed answer (a result, or an error with a known code and a message
naming what was wrong), never an internal error, and the
daemon must go on serving: after every batch it still answers server.info, and at the end the
jobs it held are intact. The random draws are seeded, so a failure repeats.
"""
import json
import os
import random
import sys

sys.setrecursionlimit(20000)  # the deeply nested params are encoded by json.dumps

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from daemon_test import FILLET, Daemon, run_cases  # noqa: E402

METHODS = ["server.info", "adapters.list", "job.get", "job.list", "job.cancel", "job.result",
           "job.trajectory", "job.mesh", "job.watch", "job.unwatch", "history.query",
           "geometry.check", "auth", "job.submit"]
FIELDS = ["job", "seq", "format", "project", "state", "limit", "order", "geometry", "adapter",
          "metric", "area", "token", "evaluation", "mesh", "verbose", "params", "spec",
          "content", "path", "sha256", "files", "name", "ga", "variables", "fixed", "seed",
          "areas", "sweep", "study", "warm_start", "priority", "size", "default"]
# Codes an answer may carry (proto/PROTOCOL.md, Errors); -32603 (internal) is not among them:
# a broken request must never look like the daemon's own failure.
CODES = {-32700, -32600, -32601, -32602, -32000, -32001, -32002, -32003, -32004, -32005,
         -32006, -32007}


def scalars(rnd, jobs):
    return [None, True, False, 0, -1, 1, 2 ** 31, -2 ** 63, 2 ** 63 - 1, 1e308, -1e-308, 0.5,
            "", "x", "é" * rnd.randint(1, 40), "a" * rnd.choice([1, 255, 256, 4096, 70000]),
            "\u0000", "../../etc/passwd", "/etc/passwd", "job", "score", "time", "vtu", "msh",
            "done", "gmsh", "nope", "0" * 64, "f" * 64, rnd.choice(jobs), rnd.choice(jobs) + 1,
            rnd.randint(-5, 200), rnd.random() * 10]


def value(rnd, jobs, depth=0):
    r = rnd.random()
    if depth < 3 and r < 0.15:
        return [value(rnd, jobs, depth + 1) for _ in range(rnd.randint(0, 4))]
    if depth < 3 and r < 0.30:
        return {rnd.choice(FIELDS): value(rnd, jobs, depth + 1) for _ in range(rnd.randint(0, 4))}
    if r < 0.32:
        deep = []
        for _ in range(rnd.choice([10, 100, 1000])):
            deep = [deep]
        return deep
    return rnd.choice(scalars(rnd, jobs))


def templates(job, geo, hash_):
    """A valid params object of each method, to be broken one field at a time."""
    return {
        "job.get": {"job": job}, "job.cancel": {"job": job}, "job.trajectory": {"job": job},
        "job.watch": {"job": job}, "job.unwatch": {"job": job},
        "job.result": {"job": job, "mesh": "msh", "default_mesh": "vtu"},
        "job.mesh": {"job": job, "seq": 1, "format": "vtu"},
        "job.list": {"project": "default", "state": "done", "limit": 10},
        "history.query": {"geometry": hash_, "adapter": "gmsh", "metric": {"size": 0.2},
                          "limit": 5, "order": "time", "area": 3},
        "geometry.check": {"geometry": geo, "adapter": "gmsh"},
        "adapters.list": {}, "server.info": {}, "auth": {"token": "t"},
        "job.submit": {"geometry": geo, "metric": {"size": 0.2}, "seed": 3,
                       "ga": {"preset": "fast", "overrides": {"max_iterations": 2}}},
    }


def near_valid(rnd, method, jobs, geo, hash_):
    """The method's valid params with one field replaced, removed, or added."""
    p = json.loads(json.dumps(templates(rnd.choice(jobs), geo, hash_)[method]))
    r = rnd.random()
    if p and r < 0.6:
        p[rnd.choice(list(p))] = value(rnd, jobs)
    elif p and r < 0.8:
        del p[rnd.choice(list(p))]
    else:
        p[rnd.choice(FIELDS)] = value(rnd, jobs)
    return p


def params(rnd, jobs, geo):
    r = rnd.random()
    if r < 0.05:
        return rnd.choice([None, [], [1, 2], "job", 3, True])
    p = {}
    for _ in range(rnd.randint(0, 5)):
        p[rnd.choice(FIELDS)] = value(rnd, jobs)
    if rnd.random() < 0.5:
        p["job"] = rnd.choice(jobs + [0, -1, 10 ** 12, "1", 1.0])
    if rnd.random() < 0.2:
        p["geometry"] = rnd.choice([geo, {"format": "geo", "content": value(rnd, jobs)},
                                    {"format": value(rnd, jobs), "content": "Point(1)={0,0,0};"},
                                    {"path": value(rnd, jobs)}, geo["content"][:50]])
    return p


def call(c, method, p):
    """c.call, but an answer with a null id is the answer too: a request jansson cannot parse
    (a \\u0000 in a string) is refused before its id is known (-32700, id null)."""
    c.next_id += 1
    c.send_raw((json.dumps({"jsonrpc": "2.0", "id": c.next_id, "method": method,
                            "params": p}) + "\n").encode())
    while True:
        m = c.read()
        if "id" in m and (m["id"] == c.next_id or m["id"] is None):
            return m
        c.notes.append(m)


def short(v):
    """A request or answer for a failure message: long strings cut."""
    text = json.dumps(v)
    return text if len(text) < 600 else text[:600] + "... (%d bytes)" % len(text)


def check_answer(req, r):
    assert r.get("jsonrpc") == "2.0", (short(req), short(r))
    assert ("result" in r) != ("error" in r), (short(req), short(r))
    if "error" in r:
        e = r["error"]
        assert e.get("code") in CODES, (short(req), short(r))
        assert isinstance(e.get("message"), str) and e["message"], (short(req), short(r))


def case_every_method_survives_random_params(d):
    c = d.client()
    geo = {"format": "geo", "content": open(FILLET).read()}
    sub = c.result("job.submit", {"geometry": geo, "metric": {"size": 0.2},
                                  "ga": {"preset": "fast", "overrides": {"max_iterations": 6}},
                                  "seed": 1})
    _, done = c.wait_done(sub["job"], timeout=600)
    assert done["state"] == "done", done
    before = c.result("job.get", {"job": sub["job"]})
    jobs = [sub["job"]]
    seeds = os.environ.get("PARAMS_SEED", "1,2,3")
    rnd = random.Random()
    sent = 0
    for batch in range(120):
        if batch % 40 == 0:
            rnd.seed(int(seeds.split(",")[batch // 40 % len(seeds.split(","))]))
        for _ in range(50):
            method = rnd.choice(METHODS)
            if rnd.random() < 0.5:
                p = near_valid(rnd, method, jobs, geo, sub["geometry"])
            else:
                p = params(rnd, jobs, geo)
            if method == "job.submit" and rnd.random() < 0.7:
                continue  # submissions the fuzzer covers; keep the queue for the rest
            req = {"method": method, "params": p}
            r = call(c, method, p)
            check_answer(req, r)
            sent += 1
            if method == "job.submit" and "result" in r:
                jobs.append(r["result"]["job"])
                c.call("job.cancel", {"job": r["result"]["job"]})
        info = c.result("server.info")
        assert info["name"] == "meshtuned", info
    # names the store would refuse are the request's fault, said of the field
    for method, p, field in (("history.query", {"geometry": sub["geometry"], "adapter": "a" * 200},
                              "params.adapter"),
                             ("job.list", {"project": "p" * 200}, "params.project"),
                             ("job.list", {"project": "a\u0007b"}, "params.project")):
        e = c.error(method, p)
        assert e["code"] == -32602 and e["data"]["field"] == field, (method, e)
    # the job the daemon held is as it was, its result still readable
    after = c.result("job.get", {"job": sub["job"]})
    assert after["state"] == "done" and after["best_score"] == before["best_score"], after
    c.result("job.result", {"job": sub["job"]})
    assert sent > 3600, sent
    c.close()


def case_raw_lines_that_are_not_requests(d):
    c = d.client()
    rnd = random.Random(7)
    lines = [b"", b"{", b"[]", b"[1,2]", b"null", b"\"x\"", b"{\"jsonrpc\":\"2.0\"}",
             b"{\"jsonrpc\":\"2.0\",\"id\":{},\"method\":\"server.info\"}",
             b"{\"jsonrpc\":\"2.0\",\"id\":1,\"method\":7}", b"\xff\xfe\x00",
             b"{\"jsonrpc\":\"2.0\",\"id\":1,\"method\":\"server.info\",\"params\":[]}",
             b"{\"jsonrpc\":\"2.0\",\"id\":1,\"method\":\"job.get\",\"params\":{\"job\":1e400}}",
             b"[" * 100000 + b"]" * 100000]
    for _ in range(200):
        n = rnd.randint(1, 300)
        lines.append(bytes(rnd.randrange(256) for _ in range(n)).replace(b"\n", b" "))
    for line in lines:
        c.send_raw(line + b"\n")
        if line.strip() == b"":
            continue  # an empty line is no request: nothing is answered
        r = c.read()
        assert r.get("jsonrpc") == "2.0" and "error" in r, (line[:80], r)
        assert r["error"]["code"] in CODES, (line[:80], r)
    assert c.result("server.info")["name"] == "meshtuned"
    c.close()


CASES = [case_raw_lines_that_are_not_requests, case_every_method_survives_random_params]


def main():
    return run_cases("params", CASES, sys.argv[1:])


if __name__ == "__main__":
    sys.exit(main())
