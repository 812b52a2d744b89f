#!/usr/bin/env python3
"""Integration tests of meshtuned as its clients see it: the real daemon on a free loopback port
with a temporary state directory and SQLite file, real gmsh workers, the real `meshtune` client.

Each case starts what it needs and cleans up after itself. Prints one line per case and a
closing "daemon: N passed, M failed" line that scripts/run-tests adds to the totals.
Usage: daemon_test.py [CASE...]   (BUILD selects the build directory, default "build")
"""
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import traceback

BUILD = os.environ.get("BUILD", "build")
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
MESHTUNED = os.path.join(ROOT, BUILD, "meshtuned")
MESHTUNE = os.path.join(ROOT, BUILD, "meshtune")
FILLET = os.path.join(ROOT, "data", "fillet.geo")
SQUARE = os.path.join(ROOT, "tests", "data", "square_quad.geo")
ENV = dict(os.environ)
# The workers are gmsh processes under ASan in `make check`: gmsh's own leaks at exit are not
# ours, and the Algorithm=8 crash must stay a real SIGSEGV (see tests/test_worker_gmsh.c).
ENV.setdefault("ASAN_OPTIONS", "detect_leaks=0:handle_segv=0")


class Daemon:
    """A meshtuned process on 127.0.0.1:<free port> with its own state directory."""

    def __init__(self, state=None, extra=(), listen="127.0.0.1:0", port_file=None):
        self.state = state or tempfile.mkdtemp(prefix="meshtuned-test-")
        self.extra = list(extra)
        self.listen = listen
        self.proc = None
        self.port = None
        self.log = os.path.join(self.state, "daemon.log")
        # Outside the state directory when that may be full (robust_test's full disk).
        self.port_file = port_file or os.path.join(self.state, "port")

    def start(self, timeout=30, own_session=False):
        port_file = self.port_file
        if os.path.exists(port_file):
            os.unlink(port_file)
        args = [MESHTUNED, "--state-dir", self.state, "--listen", self.listen,
                "--port-file", port_file] + self.extra
        self.proc = subprocess.Popen(args, stdout=subprocess.DEVNULL,
                                     stderr=open(self.log, "ab"), env=ENV,
                                     start_new_session=own_session)
        deadline = time.time() + timeout
        while time.time() < deadline:
            if self.proc.poll() is not None:
                raise AssertionError("meshtuned exited with %s: %s" % (self.proc.returncode,
                                                                     self.tail()))
            if os.path.exists(port_file):
                self.port = int(open(port_file).read())
                return self
            time.sleep(0.05)
        raise AssertionError("meshtuned did not start: " + self.tail())

    def tail(self):
        try:
            return open(self.log, errors="replace").read()[-3000:]
        except OSError:
            return ""

    def stop(self, sig=signal.SIGTERM, timeout=30):
        if self.proc and self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
                raise AssertionError("meshtuned did not stop on %s" % sig)
        return self.proc.returncode

    def client(self):
        return Client(self.port)

    def cli(self, *args, check=True, timeout=300):
        env = dict(ENV, MESHTUNE_CONNECT="127.0.0.1:%d" % self.port)
        r = subprocess.run([MESHTUNE] + list(args), capture_output=True, text=True, env=env,
                           timeout=timeout)
        if check and r.returncode != 0:
            raise AssertionError("meshtune %s: exit %d: %s%s" % (" ".join(args), r.returncode,
                                                              r.stdout, r.stderr))
        return r

    def cleanup(self):
        try:
            self.stop(signal.SIGKILL)
        except Exception:
            pass
        shutil.rmtree(self.state, ignore_errors=True)


class Client:
    """A line-oriented JSON-RPC client that keeps notifications aside."""

    def __init__(self, port):
        self.sock = socket.create_connection(("127.0.0.1", port), timeout=120)
        self.buf = b""
        self.next_id = 0
        self.notes = []

    def send_raw(self, data):
        self.sock.sendall(data)

    def read(self):
        while b"\n" not in self.buf:
            chunk = self.sock.recv(65536)
            if not chunk:
                raise EOFError("connection closed")
            self.buf += chunk
        line, self.buf = self.buf.split(b"\n", 1)
        return json.loads(line)

    def call(self, method, params=None):
        self.next_id += 1
        req = {"jsonrpc": "2.0", "id": self.next_id, "method": method}
        if params is not None:
            req["params"] = params
        self.send_raw((json.dumps(req) + "\n").encode())
        while True:
            m = self.read()
            if "id" in m and m["id"] == self.next_id:
                return m
            self.notes.append(m)

    def result(self, method, params=None):
        r = self.call(method, params)
        assert "result" in r, "%s: %s" % (method, r)
        return r["result"]

    def error(self, method, params=None):
        r = self.call(method, params)
        assert "error" in r, "%s should fail: %s" % (method, r)
        return r["error"]

    def wait_done(self, job, timeout=300):
        """Watches `job` until job.done; returns (progress notifications, done params)."""
        self.result("job.watch", {"job": job})
        progress, deadline = [], time.time() + timeout
        for m in self.notes:
            if m.get("method") == "job.done" and m["params"]["job"] == job:
                return progress, m["params"]
        self.notes = []
        while time.time() < deadline:
            m = self.read()
            if m.get("method") == "job.progress" and m["params"]["job"] == job:
                progress.append(m["params"])
            elif m.get("method") == "job.done" and m["params"]["job"] == job:
                return progress, m["params"]
        raise AssertionError("job %d did not finish" % job)

    def close(self):
        self.sock.close()


# Small GA runs: the assertions do not depend on the size of the search, and the suite also runs
# under AddressSanitizer in CI.
SMALL = {"initial_population": 10, "population": 6, "max_iterations": 30}
MEDIUM = {"initial_population": 12, "population": 8, "max_iterations": 45}


# The adapter's recommended variables without Gmsh's algorithm 9, whose mesh depends on heap
# addresses: two worker processes (a restart, a second instance, a Slurm step) may mesh the same
# parameters differently (README, "same parameters, same mesh"), and these tests compare whole
# GA runs across processes exactly.
VARIABLES = [
    {"name": "Mesh.MeshSizeMax", "relative": True, "min": 0.67, "max": 1.5},
    {"name": "Mesh.MeshSizeFactor", "min": 0.5, "max": 2.0},
    {"name": "Mesh.MeshSizeFromCurvature", "min": 0, "max": 12},
    {"name": "Mesh.Algorithm", "values": [1, 2, 5, 6]},
    {"name": "Mesh.RecombineAll"},
    {"name": "Mesh.RecombinationAlgorithm"},
    {"name": "Mesh.Smoothing", "min": 0, "max": 10},
]


def gmsh_registry(path, instances=2, launcher=None):
    """Writes an adapter registry of the gmsh worker alone (`instances` of it, each started
    through `launcher`, e.g. srun, when given) to path; returns path."""
    entry = {"name": "gmsh", "executable": os.path.join(ROOT, BUILD, "meshtune-worker-gmsh"),
             "instances": instances}
    if launcher:
        entry["launcher"] = launcher
    with open(path, "w") as f:
        json.dump({"adapters": [entry]}, f)
    return path


def fillet_spec(**over):
    spec = {"project": "test", "geometry": {"format": "geo", "content": open(FILLET).read()},
            "variables": VARIABLES, "metric": {"size": 0.1},
            "ga": {"preset": "fast", "overrides": SMALL}, "seed": 3}
    spec.update(over)
    return spec


# ---- cases ----

def case_full_job_and_identical_resubmission(d):
    # --verbose: the workers log Gmsh's "Meshing ..." lines, so the log shows any mesh made.
    d.stop()
    d.extra.append("--verbose")
    d.start()
    c = d.client()
    job = c.result("job.submit", fillet_spec())["job"]
    progress, done = c.wait_done(job)
    assert done["state"] == "done", done
    res = c.result("job.result", {"job": job, "mesh": "msh"})
    assert res["meshes"] >= 10, res
    assert res["best"]["score"] <= res["default"]["score"], \
        "the best is never worse than the default mesh: %s" % res
    assert res["mesh"]["content"].startswith("$MeshFormat"), res["mesh"]
    assert progress and all("seq" in p for p in progress)
    # The same job again meshes nothing: every candidate is a clone found in the store, and
    # its result's mesh is the stored mesh of that best, not the best meshed again.
    logged = len(open(d.log, errors="replace").read())
    job2 = c.result("job.submit", fillet_spec())["job"]
    _, done2 = c.wait_done(job2)
    res2 = c.result("job.result", {"job": job2, "mesh": "msh"})
    meshing = [line for line in open(d.log, errors="replace").read()[logged:].splitlines()
               if "Meshing" in line]
    assert not meshing, "the resubmission meshed: %s" % meshing[:5]
    assert res2["mesh"] == res["mesh"], "the resubmission's mesh is not the original's"
    assert res2["meshes"] == 0, "identical resubmission meshed %d times" % res2["meshes"]
    assert res2["cached"] > 0
    assert res2["best"]["params"] == res["best"]["params"], (res2["best"], res["best"])
    assert abs(res2["best"]["score"] - res["best"]["score"]) < 1e-12
    # Watching a job that already ended: the answer, then job.done at once.
    c.result("job.watch", {"job": job})
    done_again = c.read()
    assert done_again.get("method") == "job.done" and done_again["params"]["job"] == job, \
        done_again
    ads = {a["name"]: a for a in c.result("adapters.list")["adapters"]}
    assert "gmsh" in ads and "netgen" in ads, ads.keys()
    rec = {v["name"]: v for v in ads["gmsh"]["recommended"]}
    assert rec["Mesh.MeshSizeMax"].get("relative") is True, rec
    assert 8 not in rec["Mesh.Algorithm"]["values"], rec["Mesh.Algorithm"]


def case_other_project_and_weights_reuse_history(d):
    c = d.client()
    job = c.result("job.submit", fillet_spec())["job"]
    c.wait_done(job)
    spec = fillet_spec(project="other",
                       metric={"size": 0.1, "weights": {"pattern": 5, "count": 0.5}})
    job2 = c.result("job.submit", spec)["job"]
    c.wait_done(job2)
    r1 = c.result("job.result", {"job": job})
    r2 = c.result("job.result", {"job": job2})
    assert r2["cached"] > 0, "another project must reuse the history: %s" % r2
    # A cached evaluation is re-scored under the job's own weights.
    b = r2["default"]["breakdown"]
    want = 5 * b["pattern"] + 2 * b["element_quality"] + 0.5 * b["element_count"] + \
        3 * b["triangle"] + 10 * b["oversize"] + 10 * b["invalid"] + 3 * b["resolution"]
    assert abs(b["total"] - want) < 1e-9, (b, want)
    assert abs(r2["default"]["score"] - r1["default"]["score"]) > 1e-6
    h = c.result("history.query", {"geometry": {"format": "geo",
                                                "content": open(FILLET).read()},
                                   "metric": {"size": 0.1}, "limit": 5})
    assert h["count"] == 5 and h["evaluations"][0]["score"] <= h["evaluations"][1]["score"], h


def case_concurrent_jobs_and_cancel(d):
    c = d.client()
    a = c.result("job.submit", fillet_spec(seed=11, ga={"preset": "medium",
                                                        "overrides": MEDIUM}))["job"]
    b = c.result("job.submit", fillet_spec(seed=12, project="p2"))["job"]
    x = c.result("job.submit", fillet_spec(seed=13, ga={"preset": "slow"}))["job"]
    r = c.result("job.cancel", {"job": x})
    assert r["state"] == "cancelled"
    _, da = c.wait_done(a)
    _, db = c.wait_done(b)
    assert da["state"] == "done" and db["state"] == "done", (da, db)
    assert c.result("job.get", {"job": x})["state"] == "cancelled"
    e = c.error("job.cancel", {"job": a})
    assert e["code"] == -32007, e
    listed = c.result("job.list", {"project": "p2"})["jobs"]
    assert [j["job"] for j in listed] == [b], listed


def run_to_end(d, spec):
    c = d.client()
    job = c.result("job.submit", spec)["job"]
    c.wait_done(job)
    return c.result("job.result", {"job": job})


def case_kill9_resume_same_result(d):
    # Reference: the job uninterrupted, on its own daemon and database.
    ref_d = Daemon().start()
    try:
        ref = run_to_end(ref_d, fillet_spec(seed=21))
    finally:
        ref_d.cleanup()
    c = d.client()
    job = c.result("job.submit", fillet_spec(seed=21))["job"]
    # into the second generation (10 + the reference + some of 6)
    c = kill9_during(d, c, job, 16)
    prog = c.result("job.get", {"job": job})
    assert prog["state"] in ("running", "queued", "done"), prog
    _, done = c.wait_done(job) if prog["state"] != "done" else (None, prog)
    res = c.result("job.result", {"job": job})
    assert res["best"]["params"] == ref["best"]["params"], (res["best"], ref["best"])
    assert abs(res["best"]["score"] - ref["best"]["score"]) < 1e-12
    assert res["meshes"] == ref["meshes"], \
        "committed evaluations must not be meshed again: %d vs %d" % (res["meshes"],
                                                                     ref["meshes"])
    assert "resumed" in d.tail()


def case_sigterm_checkpoints_and_exits_0(d):
    c = d.client()
    job = c.result("job.submit", fillet_spec(seed=31, ga={"preset": "medium",
                                                          "overrides": MEDIUM}))["job"]
    c.result("job.watch", {"job": job})
    while len([m for m in c.notes if m.get("method") == "job.progress"]) < 5:
        c.notes.append(c.read())
    rc = d.stop(signal.SIGTERM)
    assert rc == 0, "SIGTERM must exit 0, got %s" % rc
    d.start()
    c = d.client()
    _, done = c.wait_done(job)
    assert done["state"] == "done", done


def case_bad_requests_get_errors_while_a_job_runs(d):
    # A small request-line limit, so that going over it is cheap to test.
    cfg = os.path.join(d.state, "meshtuned.json")
    with open(cfg, "w") as f:
        json.dump({"limits": {"max_line": 1 << 20}}, f)
    d.stop()
    d.extra = ["--config", cfg]
    d.start()
    busy = d.client()
    job = busy.result("job.submit", fillet_spec(seed=41, ga={"preset": "medium",
                                                             "overrides": MEDIUM}))["job"]
    c = d.client()

    def raw(line):
        c.send_raw(line)
        return c.read()

    assert raw(b'{"jsonrpc": "2.0", "id": 1, "method": \n')["error"]["code"] == -32700
    r = raw(b'{"jsonrpc":"2.0","id":2,"method":"job.get","params":{"job":1,"job":2}}\n')
    assert r["error"]["code"] == -32700 and "duplicate" in r["error"]["message"], r
    assert raw(b'[1,2]\n')["error"]["code"] == -32600
    assert raw(b'{"jsonrpc":"1.0","id":3,"method":"server.info"}\n')["error"]["code"] == -32600
    e = c.error("job.start")
    assert e["code"] == -32601 and "job.start" in e["message"], e
    e = c.error("job.get", {"job": "seven"})
    assert e["code"] == -32602 and "params.job" in e["message"], e
    e = c.error("job.get", {"job": 999999})
    assert e["code"] == -32003, e
    e = c.error("job.submit", fillet_spec(adapter="ansys"))
    assert e["code"] == -32004 and "ansys" in e["message"], e
    e = c.error("job.submit", fillet_spec(variables=[{"name": "Mesh.Beauty"}]))
    assert e["code"] == -32602 and "Mesh.Beauty" in e["message"], e
    e = c.error("job.submit", fillet_spec(variables=[{"name": "Mesh.MeshSizeFactor",
                                                      "min": 0.1, "max": 99}]))
    assert e["code"] == -32602 and "variables[0].max" in e["message"], e
    marker = os.path.join(d.state, "pwned")
    geo = 'SystemCall "touch %s";\nPoint(1) = {0,0,0};\n' % marker
    e = c.error("job.submit", fillet_spec(geometry={"format": "geo", "content": geo}))
    assert e["code"] == -32005 and "SystemCall" in e["message"], e
    assert not os.path.exists(marker)
    e = c.error("job.submit", fillet_spec(geometry={"path": "/etc/passwd", "format": "geo"}))
    assert e["code"] == -32602 and "geometry" in e["message"], e
    # A geometry the mesher cannot load is refused at submission with the mesher's reason,
    # naming the geometry as submitted (tests/integration/geometry_test.py has the rest).
    e = c.error("job.submit", fillet_spec(geometry={"format": "step",
                                                    "content": "ISO-10303-21;\nnonsense\n"}))
    assert e["code"] == -32005 and "Gmsh cannot read it" in e["message"], e
    assert e["message"].startswith("the submitted geometry"), e
    # A line over the limit gets -32002 and the connection stays usable.
    big = b'{"jsonrpc":"2.0","id":9,"method":"server.info","params":{"x":"' + \
        b"a" * (1100 * 1024) + b'"}}\n'
    r = raw(big)
    assert r["error"]["code"] == -32002, r
    assert c.result("server.info")["name"] == "meshtuned"
    # Meanwhile the other client's job kept running to its end.
    _, done = busy.wait_done(job)
    assert done["state"] == "done", done


def case_token_auth_off_loopback(d):
    token = os.path.join(d.state, "token")
    with open(token, "w") as f:
        f.write("s3cret-token-for-tests-0123456789\n")
    d.stop()
    # 0.0.0.0 is not a loopback address: a token is required (the test still connects over
    # loopback).
    bad = subprocess.run([MESHTUNED, "--state-dir", d.state, "--listen", "0.0.0.0:0"],
                         capture_output=True, text=True, env=ENV, timeout=30)
    assert bad.returncode != 0 and "token" in bad.stderr, bad.stderr
    d.listen = "0.0.0.0:0"
    d.extra = ["--token-file", token]
    d.start()
    c = d.client()
    e = c.error("server.info")
    assert e["code"] == -32001, e
    assert c.result("auth", {"token": "s3cret-token-for-tests-0123456789"})["authenticated"]
    assert c.result("server.info")["name"] == "meshtuned"
    c2 = d.client()
    e = c2.error("auth", {"token": "wrong"})
    assert e["code"] == -32001, e
    try:
        c2.read()
        raise AssertionError("a wrong token must close the connection")
    except (EOFError, ConnectionError):
        pass


def case_unix_socket_and_systemd_notify(d):
    d.stop()
    notify = os.path.join(d.state, "notify.sock")
    ns = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    ns.bind(notify)
    ns.settimeout(30)
    sock = os.path.join(d.state, "meshtuned.sock")
    ENV["NOTIFY_SOCKET"] = notify
    try:
        d.extra = ["--listen", "unix:" + sock]
        d.start()
        assert ns.recv(4096).startswith(b"READY=1"), "no READY=1 on NOTIFY_SOCKET"
        r = subprocess.run([MESHTUNE, "server", "--json", "--connect", "unix:" + sock],
                           capture_output=True, text=True, env=ENV, timeout=30)
        assert r.returncode == 0 and json.loads(r.stdout)["name"] == "meshtuned", r
        assert d.stop() == 0
        assert ns.recv(4096).startswith(b"STOPPING=1"), "no STOPPING=1 on NOTIFY_SOCKET"
    finally:
        del ENV["NOTIFY_SOCKET"]
        ns.close()


def case_cli_submit_watch_result(d):
    r = d.cli("submit", FILLET, "--preset", "fast", "--size", "0.1", "--watch")
    assert "done" in r.stdout or "best" in r.stdout, r.stdout
    jobs = json.loads(d.cli("list", "--json").stdout)["jobs"]
    job = str(jobs[0]["job"])
    out = os.path.join(d.state, "best.msh")
    d.cli("result", job, "--mesh", out)
    score = subprocess.run([MESHTUNE, "score", out, "--size", "0.1", "--json"],
                           capture_output=True, text=True)
    assert score.returncode == 0, score.stderr
    res = json.loads(d.cli("result", job, "--json").stdout)
    # The mesh the user opens is the one the result scored.
    assert abs(json.loads(score.stdout)["total"] - res["best"]["score"]) < 1e-6, \
        (score.stdout, res["best"])
    e = d.cli("status", "424242", check=False)
    assert e.returncode == 4, (e.returncode, e.stderr)


def case_regional_metrics_scored_and_keyed(d):
    """Regional metrics (metric.regions) through the daemon: the worker measures them from the
    geometry's physical groups, the breakdown carries them, an identical job is all clones, and
    other region definitions are other clone keys."""
    strip = os.path.join(ROOT, "tests", "data", "strip_regions.geo")

    def spec(layers):
        return {"project": "regions",
                "geometry": {"format": "geo", "content": open(strip).read()},
                "variables": VARIABLES[:3],
                "metric": {"size": 0.1, "regions": [
                    {"kind": "thickness", "between": ["blade_left", "blade_right"],
                     "layers": layers, "weight": 2},
                    {"kind": "pattern", "region": "strip"}]},
                "ga": {"preset": "fast", "overrides": SMALL}, "seed": 5}

    c = d.client()
    res = run_to_end(d, spec(3))
    b = res["default"]["breakdown"]
    assert [r["value"] for r in b["regions"]] == [0, 1 - 80 / 84], b["regions"]
    assert b["regions"][0]["edges"] == 40, b["regions"]
    again = run_to_end(d, spec(3))
    assert again["meshes"] == 0 and again["cached"] > 0, again
    other = run_to_end(d, spec(2))
    assert other["meshes"] > 0, "other region definitions must not be clones: %s" % other
    b2 = other["default"]["breakdown"]
    assert b2["regions"][0]["value"] == 1, b2["regions"]
    assert abs(b2["total"] - b["total"] - 2) < 1e-9, (b2["total"], b["total"])
    # A malformed region is refused at submission, naming the field.
    bad = spec(3)
    bad["metric"]["regions"][0].pop("layers")
    e = c.error("job.submit", bad)
    assert "metric.regions[0].layers" in e["message"], e


def process_tree(root):
    """{pid: depth} of root's descendants (children at depth 1), from /proc."""
    parent = {}
    for name in os.listdir("/proc"):
        if name.isdigit():
            try:
                stat = open("/proc/%s/stat" % name).read()
            except OSError:
                continue
            parent[int(name)] = int(stat[stat.rindex(")") + 2:].split()[1])
    depth, grew = {root: 0}, True
    while grew:
        grew = False
        for pid, ppid in parent.items():
            if pid not in depth and ppid in depth:
                depth[pid] = depth[ppid] + 1
                grew = True
    del depth[root]
    return depth


def scheduling(pid):
    """(policy, nice, the autogroup's nice or None) of a process."""
    try:
        ag = open("/proc/%d/autogroup" % pid).read().split()
        ag_nice = int(ag[ag.index("nice") + 1])
    except (OSError, ValueError):
        ag_nice = None
    return os.sched_getscheduler(pid), os.getpriority(os.PRIO_PROCESS, pid), ag_nice


def meshing_tree(d):
    """Starts a job and returns the daemon's process tree once an evaluation child (depth 3:
    worker, geometry process, child) exists, with each process's scheduling; the job is
    cancelled."""
    c = d.client()
    job = c.result("job.submit", fillet_spec(seed=21, ga={"preset": "slow"}))["job"]
    deadline, tree = time.time() + 60, {}
    while time.time() < deadline:
        tree = process_tree(d.proc.pid)
        if max(tree.values(), default=0) >= 3:
            break
        time.sleep(0.02)
    got = {}
    for pid, depth in tree.items():
        try:
            got[pid] = (depth,) + scheduling(pid) + (os.getsid(pid), os.getpgid(pid),
                                                     frozenset(os.sched_getaffinity(pid)))
        except OSError:
            pass  # an evaluation child that ended meanwhile
    c.result("job.cancel", {"job": job})
    assert max((g[0] for g in got.values()), default=0) >= 3, got
    return got


def expect_workers(d, extra, policy, nice, own_session=False, spread=False):
    """Restarts d with `extra` (None: as it is), in a session of its own if `own_session`, and
    checks every process under it while a job meshes: the scheduling policy and the nice; each
    worker leading a process group of its own (the daemon's kill reaches all it started) that
    its geometry processes stay in; and the session: the daemon's own, with its autogroup
    (where the kernel has autogroups, a session of their own would share the CPUs with the
    daemon's loop as another session, whatever their policy), when the daemon leads it, or
    each worker's own when the daemon shares its session with other work (this test's). The
    daemon itself stays under SCHED_OTHER at the caller's nice, on all of the caller's CPUs.
    `spread`: with two or more CPUs, each worker's processes run on one CPU, the worker's, and
    an adapter's workers on different ones; otherwise everything runs on the daemon's CPUs."""
    if extra is not None or own_session:
        d.stop()
        if extra is not None:
            d.extra = list(extra)
        d.start(own_session=own_session)
    normal = (os.SCHED_OTHER, os.getpriority(os.PRIO_PROCESS, 0))
    cpus = frozenset(os.sched_getaffinity(0))
    assert scheduling(d.proc.pid)[:2] == normal, scheduling(d.proc.pid)
    ag, sid = scheduling(d.proc.pid)[2], os.getsid(d.proc.pid)
    assert (sid == d.proc.pid) == own_session, (sid, d.proc.pid)
    tree = meshing_tree(d)
    pinned = spread and len(cpus) >= 2
    for pid, got in tree.items():
        depth, pol, ni, ag_nice, s, pg, aff = got
        assert (pol, ni) == (policy, nice), (pid, got)
        assert depth > 1 or pg == pid, ("a worker leads its own process group", pid, got)
        if depth == 2:
            worker = [p for p, g in tree.items() if g[0] == 1 and g[5] == pg]
            assert worker, ("a geometry process stays in its worker's group", pid, got)
        if own_session:
            assert s == sid and ag_nice == ag, ("in the daemon's session", pid, got)
        else:
            assert s != sid, ("each worker in a session of its own", pid, got)
            assert depth > 1 or s == pid, ("a worker leads its session", pid, got)
        if not pinned:
            assert aff == cpus, ("on the daemon's CPUs", pid, got)
        elif depth == 1:
            assert len(aff) == 1 and aff <= cpus, ("a worker on a CPU of its own", pid, got)
    if pinned:
        workers = {pid: g for pid, g in tree.items() if g[0] == 1}
        assert len({g[6] for g in workers.values()}) >= 2, ("workers on different CPUs", workers)
        for pid, g in tree.items():
            if g[0] > 1 and g[5] in workers:  # the geometry processes, in the worker's group
                assert g[6] == workers[g[5]][6], ("a worker's processes on its CPU", pid, g)
    assert frozenset(os.sched_getaffinity(d.proc.pid)) == cpus, "the daemon kept its CPUs"
    assert scheduling(d.proc.pid)[:2] == normal, scheduling(d.proc.pid)
    if own_session:
        d.stop()
        d.start()


def case_workers_yield_to_the_daemon(d):
    # A daemon that shares its session with other work (this test's) starts every worker in a
    # session of its own, and by default every process under it (workers, geometry processes,
    # evaluation children) runs as the daemon does: SCHED_OTHER at its nice.
    mine = os.getpriority(os.PRIO_PROCESS, 0)
    expect_workers(d, None, os.SCHED_OTHER, mine)
    # A daemon leading a session of its own (as systemd starts it) keeps its workers in it,
    # by default under SCHED_IDLE (its loop takes a CPU from a mesh at once), each worker and
    # all it starts on a CPU of its own.
    expect_workers(d, None, os.SCHED_IDLE, mine, own_session=True, spread=True)
    # --worker-affinity none there: unpinned; spread in the shell's session: pinned.
    expect_workers(d, ["--worker-affinity", "none"], os.SCHED_IDLE, mine, own_session=True)
    expect_workers(d, ["--worker-affinity", "spread"], os.SCHED_OTHER, mine, spread=True)
    # --worker-policy batch: every process under the daemon under SCHED_BATCH at its nice;
    # the daemon's loop is not batch work.
    expect_workers(d, ["--worker-policy", "batch"], os.SCHED_BATCH, mine)
    # --worker-policy batch --worker-nice 10: also 10 nicer.
    expect_workers(d, ["--worker-policy", "batch", "--worker-nice", "10"], os.SCHED_BATCH,
                   min(mine + 10, 19))
    # --worker-policy normal in a session of its own: as the daemon, in its session, spread.
    expect_workers(d, ["--worker-policy", "normal"], os.SCHED_OTHER, mine, own_session=True,
                   spread=True)
    # --worker-nice 5 alone: the default policy, 5 nicer.
    expect_workers(d, ["--worker-nice", "5"], os.SCHED_OTHER, min(mine + 5, 19))

CASES = [
    case_full_job_and_identical_resubmission,
    case_other_project_and_weights_reuse_history,
    case_concurrent_jobs_and_cancel,
    case_kill9_resume_same_result,
    case_sigterm_checkpoints_and_exits_0,
    case_bad_requests_get_errors_while_a_job_runs,
    case_token_auth_off_loopback,
    case_unix_socket_and_systemd_notify,
    case_cli_submit_watch_result,
    case_regional_metrics_scored_and_keyed,
    case_workers_yield_to_the_daemon,
]


class Skip(Exception):
    """Raised by a case that cannot run here (a missing kernel feature, no root): it is counted
    and printed as skipped, with the reason, never as passed."""


def run_each(suite, cases, names, make, finish, tail=lambda fixture: ""):
    """Runs each case (named case_<name>) on a fixture of its own: make() builds it, the case
    gets it, finish(fixture) cleans up whatever happened. Prints a line per case and the
    closing "SUITE: N passed, M failed, K skipped" line scripts/run-tests reads; a case that
    raises Skip counts as skipped. Returns the exit status."""
    passed = failed = skipped = 0
    for case in cases:
        name = case.__name__[5:]
        if names and name not in names:
            continue
        fixture = None
        t0 = time.time()
        try:
            fixture = make()
            case(fixture)
            passed += 1
            print("ok   %-55s %.1fs" % (name, time.time() - t0), flush=True)
        except Skip as why:
            skipped += 1
            print("skip %-55s %s" % (name, why), flush=True)
        except Exception:
            failed += 1
            print("FAIL %s\n%s%s" % (name, traceback.format_exc(),
                                     tail(fixture) if fixture is not None else ""), flush=True)
        finally:
            if fixture is not None:
                finish(fixture)
    print("%s: %d passed, %d failed, %d skipped" % (suite, passed, failed, skipped))
    return 1 if failed else 0


def run_cases(suite, cases, names=()):
    """run_each with a fresh, started daemon per case (its log shown when a case fails)."""
    return run_each(suite, cases, names, lambda: Daemon().start(), Daemon.cleanup,
                    lambda d: "\n--- daemon log ---\n" + d.tail())


def kill9_during(d, c, job, progress, between=None):
    """Watches `job` until `progress` job.progress notifications arrived, then kills the daemon
    with SIGKILL and starts it again on the same state (calling between() while it is down).
    Returns a new client."""
    c.result("job.watch", {"job": job})
    seen = 0
    while seen < progress:
        m = c.read()
        if m.get("method") == "job.progress":
            seen += 1
    d.stop(signal.SIGKILL)
    if between:
        between()
    d.start()
    return d.client()


def main():
    return run_cases("daemon", CASES, sys.argv[1:])


if __name__ == "__main__":
    sys.exit(main())
