#!/usr/bin/env python3
"""Integration tests of what meshtuned does when something other than the parameters fails: a
geometry that cannot be loaded, an accident in a worker (a signal from outside, a failed
write), a full disk under the state directory, a second daemon on the same directory.

The real daemon and, where a mesher is asked for, real gmsh workers (daemon_test's helpers).
Where the test needs a worker to answer with a given failure cause on cue, this file is also
that worker: `robust_test.py --fake-worker` speaks the worker protocol (adapters/PROTOCOL.md)
over a one-variable space and answers each mesh request from a plan file, in order.
Prints one line per case and "robust: N passed, M failed, K skipped".
Usage: robust_test.py [CASE...]
"""
import hashlib
import json
import os
import signal
import sqlite3
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import daemon_test  # noqa: E402
import protocol_test  # noqa: E402
from daemon_test import (Daemon, ENV, MESHTUNED, SMALL, Skip, fillet_spec,  # noqa: E402
                         run_cases)

HERE = os.path.abspath(__file__)


# ---- the fake worker ----

def fake_stats(x):
    """Raw statistics of a 10x10 quad mesh whose aspect ratio grows with x: valid for
    metric_stats_from_json, and a score that depends on the parameter."""
    return {"nodes": 121, "elements": 100, "quads": 100, "triangles": 0, "inverted": 0,
            "interior4": 81, "boundary2": 36, "area": 1.0, "aspect_ratio_mean": 1.0 + x,
            "aspect_ratio_dev": 0.1 * x, "corner_angle_excess_mean": 5.0 * x,
            "corner_angle_excess_dev": 0.0, "parallel_deviation_mean": 0.0,
            "parallel_deviation_dev": 0.0, "shape_elements": 100, "shape_quads": 100,
            "max_edge": None, "oversize": 0, "longest_edge": 0.1 * (1 + x)}


def next_answer(plan_path):
    """Pops the first planned answer ("ok" once the plan is empty)."""
    try:
        plan = json.load(open(plan_path))
    except (OSError, ValueError):
        return "ok"
    if not plan:
        return "ok"
    first = plan.pop(0)
    tmp = plan_path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(plan, f)
    os.rename(tmp, plan_path)
    return first


def fake_mesh(req):
    plan = os.environ.get("FAKE_PLAN", "")
    x = float(req.get("params", {}).get("x", 0.5))
    with open(os.environ["FAKE_LOG"], "a") as log:
        log.write(json.dumps({"x": x}) + "\n")
    answer = next_answer(plan) if plan else "ok"
    if isinstance(answer, dict) and "hold" in answer:
        # Answers "ok" without a mesh file once the test creates the file named by "hold": the
        # test fills the disk meanwhile, so the daemon's own store write is the first to fail.
        while not os.path.exists(answer["hold"]):
            time.sleep(0.05)
        return {"status": "ok", "stats": fake_stats(x), "params": {"x": x}, "mesh_ms": 1.0,
                "score_ms": 0.1}
    if answer == "hang":
        while True:  # stops answering, as a worker stuck loading a geometry does
            time.sleep(1)
    if answer == "die":
        os._exit(3)  # no answer at all: the pool sees the worker die under the request
    if isinstance(answer, dict):
        a = {"status": "failed"}
        a.update(answer)
        # "{path}" stands for the geometry path the daemon sent, as a worker names it.
        a["reason"] = a.get("reason", "failed").replace("{path}", req["geometry"]["path"])
        return a
    out = (req.get("output") or {}).get("path")
    if out:
        try:
            with open(out, "w") as f:
                f.write("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n")
                f.write("$Comments\n" + "x" * int(os.environ.get("FAKE_MESH_BYTES", "1000")) +
                        "\n$EndComments\n")
        except OSError as e:
            return {"status": "failed", "cause": "environment",
                    "reason": "cannot write the mesh: %s: write failed: %s" % (out, e.strerror)}
    return {"status": "ok", "stats": fake_stats(x), "params": {"x": x}, "mesh_ms": 1.0,
            "score_ms": 0.1}


def fake_describe():
    return {"status": "ok", "adapter": "fake", "version": "1", "protocol": 1,
            "parameters": [{"name": "x", "type": "real", "min": 0.0, "max": 1.0,
                            "default": 0.5, "meaning": "a test parameter"}],
            "limits": {"timeout_ms": 30000, "memory_limit": 0, "max_line": 1048576}}


def die_with_the_daemon():
    """A real worker ends at its input's end or its own time limits, but a fake one held by its
    plan ("hang", "hold") reads nothing: without this it would outlive a daemon the test killed
    with SIGKILL, and the test run, forever."""
    try:
        import ctypes
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        return
    if os.getppid() == 1:  # the daemon died before the request took effect
        os._exit(1)


def fake_worker():
    die_with_the_daemon()
    for line in sys.stdin:
        req = json.loads(line)
        if req.get("op") == "describe":
            a = fake_describe()
        elif req.get("op") == "mesh":
            a = fake_mesh(req)
        else:
            a = {"status": "failed", "reason": "bad request: unknown op"}
        if "id" in req:
            a["id"] = req["id"]
        sys.stdout.write(json.dumps(a) + "\n")
        sys.stdout.flush()


# ---- helpers ----

class FakeDaemon(Daemon):
    """A daemon whose registry adds the fake worker as adapter "fake", with a plan and a log."""

    def __init__(self, state=None, extra=(), files=None, port_file=None):
        super().__init__(state=state, extra=extra, port_file=port_file)
        files = files or self.state  # the plan, the request log and the registry
        self.plan = os.path.join(files, "plan.json")
        self.requests = os.path.join(files, "requests.log")
        registry = os.path.join(files, "adapters.json")
        with open(registry, "w") as f:
            # A short timeout: the pool gives up on a worker that stopped answering after it
            # plus its grace.
            json.dump({"adapters": [{"name": "fake", "executable": HERE,
                                     "args": ["--fake-worker"], "timeout_ms": 1000}]}, f)
        self.extra += ["--adapters", registry]

    def start(self, timeout=30):
        ENV["FAKE_PLAN"] = self.plan
        ENV["FAKE_LOG"] = self.requests
        return super().start(timeout)

    def set_plan(self, answers):
        with open(self.plan, "w") as f:
            json.dump(answers, f)

    def requested(self):
        try:
            return [json.loads(line)["x"] for line in open(self.requests)]
        except OSError:
            return []


def fake_spec(**over):
    spec = {"project": "test", "adapter": "fake",
            "geometry": {"format": "geo", "content": "// a test geometry\n"},
            "variables": [{"name": "x", "min": 0.0, "max": 1.0, "bits": 4}],
            "ga": {"preset": "fast", "overrides": {"initial_population": 4, "population": 4,
                                                   "max_iterations": 6}}, "seed": 5}
    spec.update(over)
    return spec


def history(c, geometry_hash, adapter):
    return c.result("history.query", {"geometry": geometry_hash, "adapter": adapter,
                                      "limit": 1000})["evaluations"]


def poll(what, fn, timeout):
    deadline = time.time() + timeout
    while time.time() < deadline:
        v = fn()
        if v:
            return v
        time.sleep(0.1)
    raise AssertionError("timed out waiting for " + what)


# ---- cases: failure causes ----

def case_accident_retried_then_job_fails_and_next_job_meshes_it(d):
    """An evaluation that keeps failing for a reason outside its parameters is retried with a
    backoff, then fails the job with the reason; nothing is cached, so a job in another
    project meshes the same parameters itself."""
    d.set_plan([{"cause": "environment", "reason": "mesher crashed: SIGKILL"}] * 4)
    c = d.client()
    sub = c.result("job.submit", fake_spec())
    _, done = c.wait_done(sub["job"], timeout=120)
    assert done["state"] == "failed", done
    assert "outside its parameters" in done["error"] and "SIGKILL" in done["error"], done
    job = c.result("job.get", {"job": sub["job"]})
    assert job["state"] == "failed" and job["stop_reason"] == "environment", job
    assert d.requested() == [0.5] * 4, d.requested()  # the reference, tried 1 + 3 times
    assert history(c, sub["geometry"], "fake") == []
    sub2 = c.result("job.submit", fake_spec(project="other"))
    _, done2 = c.wait_done(sub2["job"], timeout=120)
    assert done2["state"] == "done", done2
    assert d.requested()[4] == 0.5, d.requested()  # meshed again, not served from the cache
    rows = history(c, sub["geometry"], "fake")
    assert rows and all(r["status"] == "ok" for r in rows), rows


def case_one_accident_is_retried_and_the_job_goes_on(d):
    """No answer at all, an accident the worker names, and an older worker's answer without a
    cause whose reason shows a signal from outside: each is retried, none is stored."""
    d.set_plan(["die", {"cause": "environment", "reason": "worker cannot fork the evaluation"},
                {"reason": "mesher crashed: SIGKILL"}])
    c = d.client()
    sub = c.result("job.submit", fake_spec())
    _, done = c.wait_done(sub["job"], timeout=120)
    assert done["state"] == "done", done
    assert d.requested()[:4] == [0.5] * 4, d.requested()
    rows = history(c, sub["geometry"], "fake")
    assert all(r["status"] == "ok" for r in rows), rows


def case_geometry_failure_fails_the_job_at_once_naming_the_users_file(d):
    d.stop()
    geodir = tempfile.mkdtemp(prefix="meshtune-geo-", dir=d.state)
    user_file = os.path.join(geodir, "wing.geo")
    with open(user_file, "w") as f:
        f.write("// the user's geometry\n")
    d.extra += ["--geometry-dir", geodir]
    d.start()
    d.set_plan([{"cause": "geometry", "reason": "{path}: Gmsh cannot read it: "
                 "'/tmp/meshtune-worker-abc123/g1.geo', line 1: syntax error"}])
    c = d.client()
    sub = c.result("job.submit", fake_spec(geometry={"format": "geo", "path": user_file}))
    _, done = c.wait_done(sub["job"], timeout=60)
    assert done["state"] == "failed", done
    err = done["error"]
    assert user_file in err and "syntax error" in err, err
    assert "geometries/" not in err and "meshtune-worker" not in err, err
    assert d.requested() == [0.5], d.requested()  # the reference only: no retry, no GA
    assert history(c, sub["geometry"], "fake") == []
    job = c.result("job.get", {"job": sub["job"]})
    assert job["stop_reason"] == "geometry" and job["error"] == err, job
    # Watching the ended job gives the same job.done, with its error.
    _, again = d.client().wait_done(sub["job"], timeout=60)
    assert again["error"] == err, again


def case_geometry_that_hangs_while_loading_fails_the_job_after_one_timeout(d):
    d.set_plan(["hang"])
    c = d.client()
    sub = c.result("job.submit", fake_spec())
    _, done = c.wait_done(sub["job"], timeout=120)
    assert done["state"] == "failed", done
    err = done["error"]
    assert err.startswith("the geometry cannot be loaded: the submitted geometry: the worker "
                          "stopped answering (timeout after"), err
    assert d.requested() == [0.5], d.requested()  # not retried
    assert history(c, sub["geometry"], "fake") == []


def gmsh_broken_geo_job(d):
    """Submits a gmsh job on a .geo with a syntax error, by path: the worker's load refuses
    it before job.submit answers. Returns (path, the error, the file's sha256)."""
    d.stop()
    geodir = tempfile.mkdtemp(prefix="meshtune-geo-", dir=d.state)
    user_file = os.path.join(geodir, "broken.geo")
    text = "Point(1) = {0, 0, 0, 0.1};\nPoint(2) = {1, 0, 0, 0.1;\n"
    with open(user_file, "w") as f:
        f.write(text)
    d.extra += ["--geometry-dir", geodir]
    d.start()
    c = d.client()
    e = c.error("job.submit", fillet_spec(geometry={"format": "geo", "path": user_file},
                                          ga={"preset": "fast", "overrides": SMALL}))
    return user_file, e, hashlib.sha256(text.encode()).hexdigest()


def case_gmsh_geo_syntax_error_names_the_users_file(d):
    """The real Gmsh worker on a .geo with a syntax error: job.submit is refused, and its
    message names the user's file, not the daemon's or the worker's copy."""
    user_file, e, _ = gmsh_broken_geo_job(d)
    assert e["code"] == -32005, e
    err = e["message"]
    assert user_file in err and "syntax error" in err, err
    assert "geometries/" not in err and "meshtune-worker" not in err, err


def case_gmsh_geo_syntax_error_is_refused_storing_nothing(d):
    """... and nothing is created or stored: no job, no evaluation of the geometry."""
    _, e, sha = gmsh_broken_geo_job(d)
    assert e["code"] == -32005, e
    c = d.client()
    assert c.result("job.list", {})["jobs"] == []
    assert history(c, sha, "gmsh") == []


def case_stored_accident_is_not_served_but_replaced(d):
    """A failure stored before causes existed whose reason shows an accident is meshed again
    by the next job, and the new result replaces the row under the same id."""
    c = d.client()
    sub = c.result("job.submit", fake_spec())
    _, done = c.wait_done(sub["job"], timeout=120)
    assert done["state"] == "done", done
    d.stop()
    db = sqlite3.connect(os.path.join(d.state, "meshtuned.db"))
    ref = db.execute("SELECT default_eval FROM jobs WHERE id = ?", (sub["job"],)).fetchone()[0]
    nrows, maxid = db.execute("SELECT count(*), max(id) FROM evaluations").fetchone()
    db.execute("UPDATE evaluations SET status = 'failed', stats = NULL, reason = ? WHERE id = ?",
               ("cannot write the mesh: x.msh: write failed: No space left on device", ref))
    db.commit()
    db.close()
    before = len(d.requested())
    d.start()
    c = d.client()
    sub2 = c.result("job.submit", fake_spec(project="other"))
    _, done2 = c.wait_done(sub2["job"], timeout=120)
    assert done2["state"] == "done", done2
    assert d.requested()[before] == 0.5, d.requested()
    d.stop()
    db = sqlite3.connect(os.path.join(d.state, "meshtuned.db"))
    status, reason = db.execute("SELECT status, reason FROM evaluations WHERE id = ?",
                                (ref,)).fetchone()
    assert (status, reason) == ("ok", None), (status, reason)
    # Replaced in place: every row the first job left is still there under its id (the second
    # job, which learnt from the first one's evaluations, may add rows of its own).
    assert db.execute("SELECT count(*) FROM evaluations WHERE id <= ?",
                      (maxid,)).fetchone()[0] == nrows
    assert db.execute("SELECT default_eval FROM jobs WHERE id = ?",
                      (sub2["job"],)).fetchone()[0] == ref
    db.close()


# ---- cases: the state directory ----

def case_second_daemon_on_the_same_state_dir_exits_1(d):
    t0 = time.time()
    r = subprocess.run([MESHTUNED, "--state-dir", d.state, "--listen", "127.0.0.1:0"],
                       capture_output=True, text=True, env=ENV, timeout=60)
    assert r.returncode == 1, (r.returncode, r.stderr)
    assert d.state in r.stderr and "pid %d" % d.proc.pid in r.stderr, r.stderr
    assert time.time() - t0 < 30
    # The first one still serves, and its lock goes with it: a restart takes it again.
    assert d.client().result("server.info") is not None
    d.stop()
    d.start()


def mount_tmpfs(path, size):
    os.makedirs(path, exist_ok=True)
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=%s,mode=0700" % size, "tmpfs", path],
                       capture_output=True, text=True)
    return r.returncode == 0, r.stderr.strip()


def fill(path):
    """Writes `path` until the file system says ENOSPC."""
    with open(path, "wb", buffering=0) as f:
        block = b"\0" * 65536
        try:
            while True:
                f.write(block)
        except OSError:
            pass
        try:
            while True:
                f.write(b"\0" * 512)
        except OSError:
            pass


def case_full_disk_pauses_jobs_loses_nothing_and_resumes(d):
    d.stop()
    mnt = os.path.join(d.state, "small")
    ok, why = mount_tmpfs(mnt, "24m")
    if not ok:
        raise Skip("cannot mount a tmpfs (%s)" % why)
    try:
        full_disk(d, mnt)
    finally:
        d.stop(signal.SIGKILL)
        subprocess.run(["umount", "-l", mnt])


def case_failed_store_write_pauses_the_job_until_there_is_room(d):
    """The database itself cannot grow: the evaluation is not told, the job pauses with
    SQLite's reason, reads go on, and once there is room it is meshed again and the job ends."""
    d.stop()
    mnt = os.path.join(d.state, "small")
    ok, why = mount_tmpfs(mnt, "8m")
    if not ok:
        raise Skip("cannot mount a tmpfs (%s)" % why)
    try:
        store_full(d, mnt)
    finally:
        d.stop(signal.SIGKILL)
        subprocess.run(["umount", "-l", mnt])


def store_full(d, mnt):
    small = FakeDaemon(state=os.path.join(mnt, "state"), files=d.state)
    small.log = d.log
    release = os.path.join(d.state, "release")
    small.set_plan([{"hold": release}])
    small.start()
    d.proc = small.proc
    c = small.client()
    sub = c.result("job.submit", fake_spec())
    job = sub["job"]
    # a watcher is told when the job pauses and when it resumes (job.state), not left silent
    w = small.client()
    w.result("job.watch", {"job": job})
    watch = subprocess.Popen([daemon_test.MESHTUNE, "watch", str(job)], stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True,
                             env=dict(ENV, MESHTUNE_CONNECT="127.0.0.1:%d" % small.port))
    first = watch.stdout.readline()  # its first line is printed once it is subscribed
    assert first.startswith("job %d" % job), first
    poll("the reference to be meshed", lambda: small.requested(), 60)
    fill(os.path.join(mnt, "filler"))
    open(release, "w").close()
    paused = poll("the job to pause", lambda: (lambda j: j if j["state"] == "paused" else None)(
        c.result("job.get", {"job": job})), 120)
    assert "cannot store an evaluation" in paused["paused_reason"], paused
    assert "full" in paused["paused_reason"], paused  # SQLite: "database or disk is full"
    assert history(c, sub["geometry"], "fake") == []
    time.sleep(1)  # a retry or two while the disk is still full: it stays paused
    assert c.result("job.get", {"job": job})["state"] == "paused"
    # a watch that starts now is told why at once, in its response
    late = small.client()
    answer = late.result("job.watch", {"job": job})
    assert answer["state"] == "paused" and "full" in answer["paused_reason"], answer
    v = protocol_test.Checked()
    v.check("job.watch", answer)
    v.verdict()
    late.close()
    # and `meshtune status` says why, not just the state
    st = small.cli("status", str(job)).stdout
    assert "paused: cannot store an evaluation" in st, st
    os.unlink(os.path.join(mnt, "filler"))
    _, done = c.wait_done(job, timeout=120)
    assert done["state"] == "done", done
    assert small.requested()[:2] == [0.5, 0.5], small.requested()
    states = []
    while True:
        m = w.read()
        if m.get("method") == "job.state":
            states.append(m["params"])
        if m.get("method") == "job.done":
            break
    assert [x["state"] for x in states] == ["paused", "running"], states
    assert "cannot store an evaluation" in states[0]["paused_reason"], states
    v = protocol_test.Checked()  # as documented in proto/schema/job.state.json
    for x in states:
        v.check("job.state", x, "notification")
    v.verdict()
    w.close()
    out, _ = watch.communicate(timeout=60)
    out = first + out
    assert watch.returncode == 0, out
    assert "paused: cannot store an evaluation" in out and "resumed" in out, out
    assert out.index("paused:") < out.index("resumed"), out
    c.close()
    small.stop()
    db = sqlite3.connect(os.path.join(mnt, "state", "meshtuned.db"))
    assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    assert db.execute("SELECT count(*) FROM evaluations WHERE status = 'failed'"
                      ).fetchone()[0] == 0
    db.close()


def case_restart_on_a_full_disk_resumes_the_job_paused_then_finishes(d):
    """A restart finds no room to write a job's geometry file for its workers: the job is not
    failed for good but resumes paused, and finishes once there is room."""
    d.stop()
    mnt = os.path.join(d.state, "small")
    ok, why = mount_tmpfs(mnt, "8m")
    if not ok:
        raise Skip("cannot mount a tmpfs (%s)" % why)
    release = os.path.join(d.state, "release")
    try:
        restart_full(d, mnt, release)
    finally:
        open(release, "w").close()  # the held worker of the killed daemon may go
        d.stop(signal.SIGKILL)
        subprocess.run(["umount", "-l", mnt])


def restart_full(d, mnt, release):
    state = os.path.join(mnt, "state")
    small = FakeDaemon(state=state, files=d.state, port_file=os.path.join(d.state, "port2"))
    small.log = d.log
    small.set_plan(["ok", {"hold": release}])
    small.start()
    d.proc = small.proc
    c = small.client()
    sub = c.result("job.submit", fake_spec())
    job = sub["job"]
    poll("a candidate in flight", lambda: len(small.requested()) >= 2, 60)
    c.close()
    small.stop(signal.SIGKILL)
    geometry = os.path.join(state, "geometries", sub["geometry"] + ".geo")
    os.unlink(geometry)
    fill(os.path.join(mnt, "filler"))
    small.start()
    d.proc = small.proc
    c = small.client()
    job_get = c.result("job.get", {"job": job})
    assert job_get["state"] == "paused", job_get
    assert "geometry file" in job_get["paused_reason"] and \
        "No space left on device" in job_get["paused_reason"], job_get
    os.unlink(os.path.join(mnt, "filler"))
    _, done = c.wait_done(job, timeout=120)
    assert done["state"] == "done", done
    assert os.path.exists(geometry)
    c.close()


def full_disk(d, mnt):
    state = os.path.join(mnt, "state")
    small = Daemon(state=state)
    small.log = d.log  # the case's log, shown on failure
    small.start()
    d.proc = small.proc
    c = small.client()
    spec = fillet_spec(ga={"preset": "fast", "overrides": {"initial_population": 10,
                                                           "population": 6,
                                                           "max_iterations": 60}})
    sub = c.result("job.submit", spec)
    job = sub["job"]
    poll("two meshes", lambda: c.result("job.get", {"job": job})["progress"].get("meshes", 0)
         >= 2, 300)
    fill(os.path.join(mnt, "filler"))
    paused = poll("the job to pause", lambda: (lambda j: j if j["state"] == "paused" else None)(
        c.result("job.get", {"job": job})), 300)
    assert paused["paused_reason"], paused
    # Reads go on while it is paused.
    listed = [j for j in c.result("job.list")["jobs"] if j["job"] == job]
    assert listed and listed[0]["state"] == "paused", listed
    before = {json.dumps(r["params"], sort_keys=True): r
              for r in history(c, sub["geometry"], "gmsh")}
    assert before, "nothing committed before the disk filled"
    c.result("job.trajectory", {"job": job})
    os.unlink(os.path.join(mnt, "filler"))
    _, done = c.wait_done(job, timeout=600)
    assert done["state"] == "done", done
    after = {json.dumps(r["params"], sort_keys=True): r
             for r in history(c, sub["geometry"], "gmsh")}
    for i, r in before.items():
        assert i in after and after[i]["status"] == r["status"], (r, after.get(i))
    bad = [r for r in after.values() if r["status"] == "failed" and
           "No space left" in (r["reason"] or "")]
    assert not bad, bad
    res = c.result("job.result", {"job": job, "mesh": "msh"})
    assert res["mesh"]["content"].startswith("$MeshFormat"), res["mesh"]["content"][:40]
    c.close()
    small.stop()
    db = sqlite3.connect(os.path.join(state, "meshtuned.db"))
    assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    assert db.execute("SELECT state FROM jobs WHERE id = ?", (job,)).fetchone()[0] == "done"
    db.close()


# ---- cases: the adapter registry ----

EXAMPLES = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(HERE))), "adapters",
                        "examples")


def write_registry(d, entries):
    with open(os.path.join(d.state, "adapters.json"), "w") as f:
        json.dump({"adapters": entries}, f)


FAKE_ENTRY = {"name": "fake", "executable": HERE, "args": ["--fake-worker"], "timeout_ms": 1000}


def adapters_by_name(c):
    return {a["name"]: a for a in c.result("adapters.list", {})["adapters"]}


def case_bad_registry_entries_are_listed_with_their_error_and_the_rest_serve(d):
    d.stop()
    bad_exec = os.path.join(d.state, "bad-exec.json")
    with open(bad_exec, "w") as f:
        json.dump({"name": "bad", "argv": [1, "{out}"], "output": "m.msh", "extensions": [".geo"],
                   "parameters": []}, f)
    write_registry(d, [FAKE_ENTRY,
                       {"name": "ghost", "executable": "/nonexistent/meshtune-worker-ghost"},
                       {"name": "typo", "executable": HERE, "colour": "red"},
                       {"name": "flat", "executable": HERE, "args": "--fake-worker"},
                       {"name": "badexec", "executable": "meshtune-worker-exec",
                        "args": ["--config", bad_exec]}])
    d.start()
    ads = poll("every adapter settled", lambda: (lambda a: a if all(
        n in a for n in ("fake", "ghost", "typo", "flat", "badexec")) else None)(
            adapters_by_name(d.client())), 60)
    assert "error" not in ads["fake"] and ads["fake"]["parameters"], ads["fake"]
    assert "gmsh" in ads and "error" not in ads["gmsh"], ads.get("gmsh")
    assert "unknown field \"colour\"" in ads["typo"]["error"], ads["typo"]
    assert "\"args\" must be an array" in ads["flat"]["error"], ads["flat"]
    assert "nonexistent" in ads["ghost"]["error"] or "cannot start" in ads["ghost"]["error"], \
        ads["ghost"]
    assert "bad-exec.json" in ads["badexec"]["error"], ads["badexec"]
    for n in ("ghost", "typo", "flat", "badexec"):
        assert set(ads[n]) == {"name", "error"}, ads[n]
    out = d.cli("adapters").stdout
    assert "typo  unavailable: " in out and "unknown field" in out, out
    c = d.client()
    sub = c.result("job.submit", fake_spec())
    _, done = c.wait_done(sub["job"], timeout=120)
    assert done["state"] == "done", done


def case_sighup_reloads_the_registry(d):
    """SIGHUP: a new exec entry joins, an entry that failed is tried again, a changed entry
    whose adapter serves keeps running (and the log says so until restart)."""
    d.stop()
    write_registry(d, [FAKE_ENTRY,
                       {"name": "late", "executable": "/nonexistent/meshtune-worker-late"}])
    d.start()
    c = d.client()
    poll("late's error", lambda: "error" in adapters_by_name(c).get("late", {}), 60)
    assert "gmsh-exec" not in adapters_by_name(c)
    write_registry(d, [dict(FAKE_ENTRY, timeout_ms=2000),
                       {"name": "late", "executable": HERE, "args": ["--fake-worker"]},
                       {"name": "gmsh-exec", "executable": "meshtune-worker-exec",
                        "args": ["--config", os.path.join(EXAMPLES, "gmsh-exec.json")]}])
    d.proc.send_signal(signal.SIGHUP)
    ads = poll("the reloaded adapters", lambda: (lambda a: a if "version" in a.get(
        "gmsh-exec", {}) and "version" in a.get("late", {}) else None)(adapters_by_name(c)), 60)
    assert "error" not in ads["late"] and "error" not in ads["gmsh-exec"], ads
    assert [p["name"] for p in ads["gmsh-exec"]["parameters"]][0] == "Mesh.Algorithm", ads
    assert "fake" in ads and "error" not in ads["fake"], ads
    assert "adapter fake changed in the registry" in d.tail() and "until the daemon restarts" \
        in d.tail(), d.tail()
    sub = c.result("job.submit", fake_spec(adapter="late"))
    _, done = c.wait_done(sub["job"], timeout=120)
    assert done["state"] == "done", done
    # A registry that no longer parses leaves everything as it was.
    with open(os.path.join(d.state, "adapters.json"), "w") as f:
        f.write("{not json")
    d.proc.send_signal(signal.SIGHUP)
    poll("the refusal in the log", lambda: "registry not reloaded" in d.tail(), 30)
    assert "version" in adapters_by_name(c)["gmsh-exec"]


# ---- cases: the log ----

def gmsh_job_log(d, extra, seed):
    d.stop()
    d.extra = [a for a in d.extra if a != "--verbose"] + extra
    open(d.log, "w").close()
    d.start()
    c = d.client()
    # Another seed each time: an identical job would find everything in the store, its best's
    # mesh included, and mesh nothing.
    sub = c.result("job.submit", fillet_spec(seed=seed, ga={"preset": "fast", "overrides": {
        "initial_population": 4, "population": 4, "max_iterations": 6}}))
    _, done = c.wait_done(sub["job"], timeout=300)
    assert done["state"] == "done", done
    d.stop()
    return open(d.log, errors="replace").read().splitlines()


def case_gmsh_is_quiet_in_the_log_unless_verbose(d):
    quiet = gmsh_job_log(d, [], 3)
    assert not [line for line in quiet if "Info" in line], quiet[:20]
    loud = gmsh_job_log(d, ["--verbose"], 4)
    assert any("Info" in line and "Meshing" in line for line in loud), loud[:20]


CASES = [
    case_accident_retried_then_job_fails_and_next_job_meshes_it,
    case_one_accident_is_retried_and_the_job_goes_on,
    case_geometry_failure_fails_the_job_at_once_naming_the_users_file,
    case_geometry_that_hangs_while_loading_fails_the_job_after_one_timeout,
    case_gmsh_geo_syntax_error_names_the_users_file,
    case_gmsh_geo_syntax_error_is_refused_storing_nothing,
    case_stored_accident_is_not_served_but_replaced,
    case_second_daemon_on_the_same_state_dir_exits_1,
    case_full_disk_pauses_jobs_loses_nothing_and_resumes,
    case_failed_store_write_pauses_the_job_until_there_is_room,
    case_restart_on_a_full_disk_resumes_the_job_paused_then_finishes,
    case_bad_registry_entries_are_listed_with_their_error_and_the_rest_serve,
    case_sighup_reloads_the_registry,
    case_gmsh_is_quiet_in_the_log_unless_verbose,
]


def main():
    # Every case gets a daemon that also knows the fake worker.
    daemon_test.Daemon = FakeDaemon
    return run_cases("robust", CASES, sys.argv[1:])


if __name__ == "__main__":
    if sys.argv[1:2] == ["--fake-worker"]:
        fake_worker()
        sys.exit(0)
    sys.exit(main())
