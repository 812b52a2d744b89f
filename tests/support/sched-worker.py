#!/usr/bin/env python3
# sched-worker.py: a scripted mesher worker for tests/test_scheduler.c (a test fixture, not a
# model of adapters/worker.c). It speaks the worker line protocol (adapters/PROTOCOL.md) just
# enough for the scheduler: each "mesh" request is answered with the statistics template
# CONTROL/stats.json, its aspect_ratio_mean moved by the parameters so that candidates score
# differently and deterministically. CONTROL (the first argument; the pool's limit flags
# follow and are ignored) steers it between requests:
#   CONTROL/env-fail   holds a number N: the next N requests fail with cause "environment"
#                      (the file counts down; shared by every worker instance)
#   CONTROL/hold       while it exists a request is not answered; CONTROL/holding says so
#   CONTROL/nomesh     while it exists no mesh file is written (the job then stores none)
# Every request's parameters are appended to CONTROL/requests, one JSON line each.
import json
import os
import sys
import time

control = sys.argv[1]


def path(name):
    return os.path.join(control, name)


def take_env_failure():
    try:
        with open(path("env-fail")) as f:
            n = int(f.read().strip() or "0")
    except FileNotFoundError:
        return False
    if n <= 0:
        return False
    tmp = path("env-fail.tmp%d" % os.getpid())
    with open(tmp, "w") as f:
        f.write(str(n - 1))
    os.replace(tmp, path("env-fail"))
    return True


with open(path("stats.json")) as f:
    template = json.load(f)

for line in sys.stdin:
    req = json.loads(line)
    rid = req.get("id")
    if req.get("op") != "mesh":
        print(json.dumps({"id": rid, "status": "failed", "reason": "unknown op",
                          "cause": "parameters"}), flush=True)
        continue
    params = req.get("params", {})
    with open(path("requests"), "a") as f:
        f.write(json.dumps(params, sort_keys=True) + "\n")
    while os.path.exists(path("hold")):
        if not os.path.exists(path("holding")):
            open(path("holding"), "w").close()
        time.sleep(0.005)
    if take_env_failure():
        print(json.dumps({"id": rid, "status": "failed", "cause": "environment",
                          "reason": "evaluation killed by SIGKILL from outside"}), flush=True)
        continue
    out = req.get("output", {}).get("path")
    if out and not os.path.exists(path("nomesh")):
        with open(out, "w") as f:
            f.write("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n")
    stats = dict(template)
    # A smooth function of the parameters with its minimum inside the ranges the tests use.
    x = sum((float(v) - 0.7) ** 2 for k, v in sorted(params.items()) if not k.startswith("@"))
    stats["aspect_ratio_mean"] = 1.0 + x
    print(json.dumps({"id": rid, "status": "ok", "stats": stats, "mesh_ms": 1.0,
                      "score_ms": 0.1}), flush=True)
