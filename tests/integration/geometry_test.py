#!/usr/bin/env python3
"""Integration test of geometry loading at submission: the real daemon (daemon_test.py's
Daemon) with its real gmsh and netgen workers. A geometry the mesher cannot load (a .geo
syntax error, garbage STEP, an .in2d with an undefined point, a .geo with no surface) is refused
by job.submit with -32005, the mesher's reason and the user's name for the file, never a path of
the daemon's or a worker's; a good one is accepted, and geometry.check / `meshtune check` say
what the mesher sees. Prints one line per case and "geometry: N passed, M failed".
"""
import json
import os
import socket
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from daemon_test import ENV, ROOT, fillet_spec, run_cases  # noqa: E402
from robust_test import fake_describe  # noqa: E402

HERE = os.path.abspath(__file__)
FILLET = os.path.join(ROOT, "data", "fillet.geo")
GARBAGE_STEP = os.path.join(ROOT, "tests", "data", "garbage.step")
SQUARE_IN2D = os.path.join(ROOT, "tests", "data", "square.in2d")

SYNTAX_ERROR_GEO = "Point(1) = {0, 0, 0};\nPoint(2) = {1, 0 0};\n"
BOX_GEO = 'SetFactory("OpenCASCADE");\nBox(1) = {0, 0, 0, 1, 1, 1};\n'
NO_SURFACE_GEO = "Point(1) = {0, 0, 0};\nPoint(2) = {1, 0, 0};\nLine(1) = {1, 2};\n"
UNDEFINED_POINT_IN2D = """splinecurves2dv2
5
points
1 0 0
2 1 0
3 1 1
segments
1 0 2 1 2
1 0 2 2 3
1 0 2 3 7
"""


def no_internal_path(d, message):
    assert os.path.join(d.state, "geometries") not in message, message
    assert "geometries/" not in message and "meshtune-worker" not in message, message
    assert "(scratch)" not in message and "/g0" not in message, message


def spec_of(geometry, **over):
    spec = fillet_spec(geometry=geometry)
    spec.update(over)
    return spec


def netgen_spec(geometry):
    return {"project": "test", "adapter": "netgen", "geometry": geometry,
            "metric": {"size": 0.1}, "ga": {"preset": "fast", "overrides": {
                "max_iterations": 4}}}


def user_dir(d, files):
    """A geometry folder the daemon is told of, with `files` {name: text}; restarts it."""
    d.stop()
    geodir = tempfile.mkdtemp(prefix="meshtune-geo-", dir=d.state)
    for name, text in files.items():
        with open(os.path.join(geodir, name), "w") as f:
            f.write(text)
    d.extra += ["--geometry-dir", geodir]
    d.start()
    return geodir


def job_count(c):
    return len(c.result("job.list", {}).get("jobs", []))


# ---- a stand-in worker whose inspect dies or hangs ----

def fake_worker():
    """Adapter "fake": describes one parameter; `inspect` does what $FAKE_INSPECT says."""
    for line in sys.stdin:
        req = json.loads(line)
        if req.get("op") == "describe":
            a = fake_describe()
        elif req.get("op") == "inspect" and os.environ.get("FAKE_INSPECT") == "die":
            os._exit(3)
        elif req.get("op") == "inspect" and os.environ.get("FAKE_INSPECT") == "hang":
            while True:
                time.sleep(1)
        elif req.get("op") == "inspect" and os.environ.get("FAKE_INSPECT", "").startswith("/"):
            with open(os.environ["FAKE_INSPECT"], "a") as f:  # a log of the loads asked
                f.write(req["geometry"]["sha256"] + "\n")
            a = {"status": "ok", "inspect": "ok", "geometry": {"dimension": 2}}
        else:
            a = {"status": "failed", "reason": "bad request: unknown op"}
        a["id"] = req.get("id")
        sys.stdout.write(json.dumps(a) + "\n")
        sys.stdout.flush()


def fake_daemon(d, behaviour):
    d.stop()
    registry = os.path.join(d.state, "adapters.json")
    with open(registry, "w") as f:
        json.dump({"adapters": [{"name": "fake", "executable": HERE, "args": ["--fake-worker"],
                                 "timeout_ms": 1000, "load_timeout_ms": 500}]}, f)
    d.extra += ["--adapters", registry]
    ENV["FAKE_INSPECT"] = behaviour
    try:
        d.start()
    finally:
        del ENV["FAKE_INSPECT"]
    return d.client()


FAKE_SPEC = {"project": "test", "adapter": "fake",
             "geometry": {"format": "geo", "content": "// a test geometry\n"},
             "variables": [{"name": "x", "min": 0.0, "max": 1.0, "bits": 4}],
             "ga": {"preset": "fast", "overrides": {"max_iterations": 2}}}


# ---- cases ----

def case_unloadable_geometry_is_refused_at_submit_naming_the_users_file(d):
    geodir = user_dir(d, {"wing.geo": SYNTAX_ERROR_GEO, "flat.geo": NO_SURFACE_GEO,
                          "plate.in2d": UNDEFINED_POINT_IN2D})
    c = d.client()
    with open(GARBAGE_STEP, "rb") as f:
        garbage = f.read()
    import base64
    cases = [
        ("syntax error", spec_of({"path": os.path.join(geodir, "wing.geo")}),
         os.path.join(geodir, "wing.geo"), None),
        ("no surface", spec_of({"path": os.path.join(geodir, "flat.geo")}),
         os.path.join(geodir, "flat.geo"), "no surface"),
        ("garbage step", spec_of({"format": "step",
                                  "content_base64": base64.b64encode(garbage).decode()}),
         "the submitted geometry", None),
        ("undefined point", netgen_spec({"path": os.path.join(geodir, "plate.in2d")}),
         os.path.join(geodir, "plate.in2d"), "point 7"),
    ]
    for what, spec, name, said in cases:
        e = c.error("job.submit", spec)
        assert e["code"] == -32005, (what, e)
        msg = e["message"]
        assert msg.startswith(name), (what, msg)
        if said:
            assert said in msg, (what, msg)
        no_internal_path(d, msg)
    assert job_count(c) == 0, c.result("job.list", {})
    # The connection still answers in order after refusals.
    assert c.result("server.info", {})["version"]


def case_good_geometry_is_accepted_and_check_reports_what_gmsh_sees(d):
    c = d.client()
    sub = c.result("job.submit", fillet_spec(ga={"preset": "fast", "overrides": {
        "initial_population": 3, "population": 2, "max_iterations": 4}}))
    assert sub["state"] == "queued", sub
    _, done = c.wait_done(sub["job"])
    assert done["state"] == "done", done
    r = c.result("geometry.check", {"geometry": {"format": "geo",
                                                 "content": open(FILLET).read()}})
    assert r["inspect"] == "ok", r
    g = r["geometry"]
    assert g["surfaces"] == 1 and g["volumes"] == 0 and g["curves"] > 0, g
    names = {(p["dim"], p["name"]) for p in g["physical_groups"]}
    assert (2, "section") in names and (1, "fillet") in names, names
    assert [round(x, 6) for x in g["bbox"]] == [0, 0, 0, 3, 2, 0], g["bbox"]
    assert abs(g["suggested_size"] - 0.18) < 1e-12 and g["dimension"] == 2, g
    # netgen: what its 2D geometry gives
    r = c.result("geometry.check", {"adapter": "netgen",
                                    "geometry": {"format": "in2d",
                                                 "content": open(SQUARE_IN2D).read()}})
    assert r["inspect"] == "ok" and r["geometry"]["surfaces"] >= 1, r
    # refusals of geometry.check are job.submit's
    e = c.error("geometry.check", {"geometry": {"format": "geo", "content": SYNTAX_ERROR_GEO}})
    assert e["code"] == -32005 and e["message"].startswith("the submitted geometry"), e
    no_internal_path(d, e["message"])
    e = c.error("geometry.check", {"geometry": {"format": "geo",
                                                "content": 'SystemCall "true";\n'}})
    assert e["code"] == -32005 and "SystemCall" in e["message"], e
    e = c.error("geometry.check", {"geometry": {"format": "geo", "content": "x"},
                                   "adapter": "ansys"})
    assert e["code"] == -32004, e
    e = c.error("geometry.check", {"geometry": {"format": "geo", "content": "x"}, "bogus": 1})
    assert e["code"] == -32602, e


def case_a_worker_that_dies_or_hangs_loading_is_an_environment_error(d):
    for behaviour, said in (("die", "worker"), ("hang", "timeout")):
        c = fake_daemon(d, behaviour)
        t0 = time.time()
        e = c.error("job.submit", FAKE_SPEC)
        assert e["code"] == -32603, (behaviour, e)
        assert e["message"].startswith("the submitted geometry could not be checked"), e
        assert said in e["message"], (behaviour, e)
        assert time.time() - t0 < 60, "bounded by the load timeout and the pool's grace"
        assert job_count(c) == 0
        d.extra = [x for x in d.extra if x != "--adapters" and not x.endswith("adapters.json")]


def case_the_same_bytes_are_loaded_once(d):
    """A submit of bytes the adapter loaded before takes what its worker saw then: no second
    load (an identical resubmission waits for no worker); other bytes are loaded."""
    log = os.path.join(d.state, "inspects.log")
    c = fake_daemon(d, log)
    try:
        for _ in range(3):
            c.result("job.submit", FAKE_SPEC)
        other = dict(FAKE_SPEC, geometry={"format": "geo", "content": "// another one\n"})
        c.result("job.submit", other)
        with open(log) as f:
            loads = f.read().split()
        assert len(loads) == 2 and loads[0] != loads[1], loads
    finally:
        d.extra = [x for x in d.extra if x != "--adapters" and not x.endswith("adapters.json")]


def case_requests_after_a_waiting_submit_run_after_it(d):
    """Pipelined: job.submit (waits for its load), job.get of the job it creates, then a
    refused submit and server.info; answers and effects come in the order sent."""
    spec = fillet_spec(ga={"preset": "fast", "overrides": {"max_iterations": 2}})
    bad = fillet_spec(geometry={"format": "geo", "content": SYNTAX_ERROR_GEO})
    lines = [{"jsonrpc": "2.0", "id": 1, "method": "job.submit", "params": spec},
             {"jsonrpc": "2.0", "id": 2, "method": "job.get", "params": {"job": 1}},
             {"jsonrpc": "2.0", "id": 3, "method": "job.submit", "params": bad},
             {"jsonrpc": "2.0", "id": 4, "method": "server.info"}]
    s = socket.create_connection(("127.0.0.1", d.port), timeout=120)
    s.sendall(b"".join(json.dumps(x).encode() + b"\n" for x in lines))
    f = s.makefile("rb")
    answers = []
    while len(answers) < 4:
        m = json.loads(f.readline())
        if "id" in m:
            answers.append(m)
    s.close()
    assert [a["id"] for a in answers] == [1, 2, 3, 4], answers
    assert answers[0]["result"]["job"] == 1, answers[0]
    assert answers[1]["result"]["job"] == 1, answers[1]
    assert answers[2]["error"]["code"] == -32005, answers[2]
    assert "result" in answers[3], answers[3]


def case_meshtune_check_exit_codes(d):
    tmp = tempfile.mkdtemp(dir=d.state)
    bad = os.path.join(tmp, "broken.geo")
    with open(bad, "w") as f:
        f.write(SYNTAX_ERROR_GEO)
    r = d.cli("check", FILLET)
    assert r.returncode == 0, r
    out = r.stdout
    assert "surfaces 1," in out and "section" in out and "suggested S" in out, out
    assert "0.18" in out, out
    r = d.cli("check", FILLET, "--json")
    j = json.loads(r.stdout)
    assert j["geometry"]["surfaces"] == 1, j
    r = d.cli("check", bad, check=False)
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    assert bad in r.stderr and "the submitted geometry" not in r.stderr, r.stderr
    no_internal_path(d, r.stderr)
    r = d.cli("check", GARBAGE_STEP, check=False)
    assert r.returncode == 2 and GARBAGE_STEP in r.stderr, (r.returncode, r.stderr)
    r = d.cli("check", SQUARE_IN2D, "--adapter", "netgen")
    assert r.returncode == 0 and "accepted by netgen" in r.stdout, r.stdout
    r = d.cli("check", check=False)
    assert r.returncode == 1, r


def case_a_size_the_geometry_cannot_take_is_refused_at_submit(d):
    c = d.client()
    # fillet.geo: bounding box 3 x 2 (area 6), diagonal 3.61
    for size, said in ((1e-300, ("1e-300", "[0, 0, 0, 3, 2, 0]", "more than 1e+300",
                                 "1e+08")),
                       (1e-4, ("0.0001", "6e+08", "1e+08")),
                       (40, ("40", "3.60555", "diagonal", "[0, 0, 0, 3, 2, 0]"))):
        e = c.error("job.submit", fillet_spec(metric={"size": size}))
        assert e["code"] == -32602, (size, e)
        assert e["data"]["field"] == "params.metric.size", (size, e)
        for s in said:
            assert s in e["message"], (size, s, e["message"])
    # a 1 x 1 x 1 box: its surface (6) over S^2 counts, not one face's area
    box = {"format": "geo", "content": BOX_GEO}
    e = c.error("job.submit", fillet_spec(geometry=box, metric={"size": 2e-4}))
    assert e["code"] == -32602 and "1.5e+08" in e["message"], e
    assert job_count(c) == 0, c.result("job.list", {})
    # at the limits: accepted
    for spec in (fillet_spec(metric={"size": 36}), fillet_spec(metric={"size": 2.5e-4}),
                 fillet_spec(geometry=box, metric={"size": 3e-4})):
        spec["ga"] = {"preset": "fast", "overrides": {"max_iterations": 1}}
        sub = c.result("job.submit", spec)
        c.result("job.cancel", {"job": sub["job"]})


def geometry_files(d):
    folder = os.path.join(d.state, "geometries")
    return sorted(os.listdir(folder)) if os.path.isdir(folder) else []


def case_geometry_check_leaves_no_file_behind(d):
    c = d.client()
    before = geometry_files(d)
    r = c.result("geometry.check", {"geometry": {"format": "geo",
                                                 "content": open(FILLET).read()}})
    assert r["inspect"] == "ok", r
    e = c.error("geometry.check", {"geometry": {"format": "geo", "content": SYNTAX_ERROR_GEO}})
    assert e["code"] == -32005, e
    assert geometry_files(d) == before, (before, geometry_files(d))
    # a job of the same bytes still has its file, also after a check of them
    sub = c.result("job.submit", fillet_spec(ga={"preset": "fast", "overrides": {
        "initial_population": 3, "population": 2, "max_iterations": 4}}))
    kept = geometry_files(d)
    assert len(kept) == len(before) + 1, kept
    c.result("geometry.check", {"geometry": {"format": "geo", "content": open(FILLET).read()}})
    assert geometry_files(d) == kept, (kept, geometry_files(d))
    _, done = c.wait_done(sub["job"])
    assert done["state"] == "done", done


def case_the_reference_mesh_counts_as_a_mesh(d):
    """meshes + cached is every trajectory row, the reference at the mesher's defaults
    included (here not the GA's seed: a relative variable starts the seed from the size)."""
    c = d.client()
    assert any(v.get("relative") for v in fillet_spec()["variables"])
    sub = c.result("job.submit", fillet_spec(ga={"preset": "fast", "overrides": {
        "initial_population": 4, "population": 3, "max_iterations": 6}}))
    progress, done = c.wait_done(sub["job"])
    assert done["state"] == "done", done
    first = progress[0]
    if first["seq"] == 1:  # watched before the reference was told
        assert first.get("default") and first["meshes"] == 1 and first["cached"] == 0, first
    last = progress[-1]
    res = c.result("job.result", {"job": sub["job"]})
    assert last["meshes"] + last["cached"] == last["evaluations"], last
    assert (last["meshes"], last["cached"]) == (res["meshes"], res["cached"]), (last, res)


CASES = [case_unloadable_geometry_is_refused_at_submit_naming_the_users_file,
         case_good_geometry_is_accepted_and_check_reports_what_gmsh_sees,
         case_a_worker_that_dies_or_hangs_loading_is_an_environment_error,
         case_the_same_bytes_are_loaded_once,
         case_requests_after_a_waiting_submit_run_after_it,
         case_meshtune_check_exit_codes,
         case_a_size_the_geometry_cannot_take_is_refused_at_submit,
         case_geometry_check_leaves_no_file_behind,
         case_the_reference_mesh_counts_as_a_mesh]


def main():
    if sys.argv[1:2] == ["--fake-worker"]:
        return fake_worker()
    return run_cases("geometry", CASES, sys.argv[1:])


if __name__ == "__main__":
    sys.exit(main())
