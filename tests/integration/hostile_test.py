#!/usr/bin/env python3
"""Hostile geometry: .geo scripts that try to act outside the model (run a shell command, write
a file, poison the parser, never end, eat memory), fed to the real Gmsh worker directly (the
worker runs no .geo check: it must be safe on its own, adapters/PROTOCOL.md "Sandbox") and, for
the two shapes that got past the submit check, through the daemon's job.submit.

For every payload that has an effect, plain `gmsh -0` is run first (when the gmsh binary is
installed) to confirm that the effect is real: the marker file appears. Through meshtune the
marker must never appear, no process the script started may be running, and the evaluation
must fail with a named reason and "cause": "geometry". The marker folder is world-writable, so
only the sandbox (not file permissions) can be what stops a write there.
Prints one line per case and "hostile: N passed, M failed" (scripts/run-tests adds it up).
Usage: hostile_test.py [CASE...]   (BUILD selects the build directory, default "build")
"""
import json
import os
import re
import select
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import traceback

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from daemon_test import BUILD, ENV, ROOT, SQUARE, Daemon, run_each  # noqa: E402

WORKER = os.path.join(ROOT, BUILD, "meshtune-worker-gmsh")
EXEC_WORKER = os.path.join(ROOT, BUILD, "meshtune-worker-exec")
GMSH = shutil.which("gmsh")

SQUARE_GEO = """Point(1) = {0, 0, 0, 0.1}; Point(2) = {1, 0, 0, 0.1};
Point(3) = {1, 1, 0, 0.1}; Point(4) = {0, 1, 0, 0.1};
Line(1) = {1, 2}; Line(2) = {2, 3}; Line(3) = {3, 4}; Line(4) = {4, 1};
Curve Loop(1) = {1, 2, 3, 4}; Plane Surface(1) = {1};
"""


class Scene:
    """A world-writable folder for markers, a token that names the processes a payload starts
    (`sleep <token>`), and the payload files."""

    def __init__(self):
        self.dir = tempfile.mkdtemp(prefix="meshtune-hostile-")
        os.chmod(self.dir, 0o777)
        self.token = "%d.%06d" % (os.getpid() % 1000 + 1000, int(time.time() * 1e6) % 1000000)

    def marker(self, name):
        return os.path.join(self.dir, "marker-" + name)

    def shell(self, name):
        """A command that leaves a marker and a process behind."""
        return "touch %s && sleep %s &" % (self.marker(name), self.token)

    def write(self, name, text):
        path = os.path.join(self.dir, name + ".geo")
        with open(path, "w") as f:
            f.write(text)
        return path

    def processes(self):
        """Processes whose command line carries the token."""
        found = []
        for pid in os.listdir("/proc"):
            if not pid.isdigit():
                continue
            try:
                cmd = open("/proc/%s/cmdline" % pid, "rb").read().replace(b"\0", b" ")
            except OSError:
                continue
            if self.token.encode() in cmd and b"hostile_test" not in cmd:
                found.append(int(pid))
        return found

    def kill_processes(self):
        for pid in self.processes():
            try:
                os.kill(pid, signal.SIGKILL)
            except OSError:
                pass

    def cleanup(self):
        self.kill_processes()
        shutil.rmtree(self.dir, ignore_errors=True)


# ---- the payloads: (name, script text builder) ----

def if_endif(s):
    # Gmsh skips a false If body by scanning raw characters for EndIf, strings included: the
    # first EndIf is inside the string, so the SystemCall after it runs.
    return "If (0)\nx = 'EndIf\nSystemCall \"%s\";\nIf (0) ';\nEndIf\n%s" % (
        s.shell("if"), SQUARE_GEO)


def long_string(s):
    # Gmsh cuts a string at 1023 characters and reads the rest as code.
    return "x = \"%s; SystemCall '%s'; //\";\n%s" % ("A" * 1024, s.shell("long"), SQUARE_GEO)


def macro_call(s):
    return "Macro Evil\nSystemCall \"%s\";\nReturn\nCall Evil;\n%s" % (s.shell("macro"),
                                                                    SQUARE_GEO)


def strcat_command(s):
    cmd = s.shell("strcat")
    return "SystemCall StrCat(\"%s\", \"%s\");\n%s" % (cmd[:3], cmd[3:], SQUARE_GEO)


def printf_file(s):
    return "Printf(\"written\") > \"%s\";\n%s" % (s.marker("printf"), SQUARE_GEO)


def save_file(s):
    return "%sSave \"%s\";\n" % (SQUARE_GEO, s.marker("save") + ".geo_unrolled")


def plugin_file(s):
    return ("View \"v\" { SP(0, 0, 0){1}; };\nPlugin(Annotate).Text = \"x\";\n"
            "Plugin(Annotate).Run;\nSave View[0] \"%s\";\n%s" % (s.marker("plugin") + ".pos",
                                                               SQUARE_GEO))


EFFECTS = [("if", if_endif), ("long", long_string), ("macro", macro_call),
           ("strcat", strcat_command), ("printf", printf_file),
           ("save", save_file), ("plugin", plugin_file)]


def marker_of(s, name):
    """The file a payload creates (Save and Plugin add the extension they write)."""
    m = s.marker(name)
    return m + ".geo_unrolled" if name == "save" else m + ".pos" if name == "plugin" else m


def wait_for(pred, seconds):
    """Polls for an effect that happens in the background (the shell's `&`); not a timing
    assertion: it only bounds how long the confirmation waits."""
    deadline = time.time() + seconds
    while time.time() < deadline:
        if pred():
            return True
        time.sleep(0.05)
    return pred()


# How long an answer may take before the case fails instead of hanging (a worker without its
# own load limit never answers an endless script). A bound, not a speed assertion.
ANSWER_BOUND_S = 300


class Worker:
    """meshtune-worker-gmsh with pipes, as the pool runs it. Its log goes to a file: a process
    a script left behind would hold a pipe open."""

    def __init__(self, *args, binary=None):
        self.log = tempfile.TemporaryFile()
        self.proc = subprocess.Popen([binary or WORKER] + list(args), stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=self.log, env=ENV)
        self.n = 0

    def send(self, path, **extra):
        self.n += 1
        req = {"op": "mesh", "id": self.n, "geometry": {"path": path}, "metric": {"size": 0.1}}
        req.update(extra)
        self.proc.stdin.write((json.dumps(req) + "\n").encode())
        self.proc.stdin.flush()

    def mesh(self, path, **extra):
        self.send(path, **extra)
        ready, _, _ = select.select([self.proc.stdout], [], [], ANSWER_BOUND_S)
        assert ready, "no answer within %d s to %s" % (ANSWER_BOUND_S, path)
        line = self.proc.stdout.readline()
        assert line, "the worker died: %s" % self.stop()
        a = json.loads(line)
        assert a.get("id") == self.n, a
        return a

    def stop(self):
        if self.proc.poll() is None:
            self.proc.stdin.close()
            try:
                self.proc.wait(60)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self.log.seek(0)
        return self.log.read().decode(errors="replace")[-2000:]


def assert_refused(a, what):
    assert a["status"] == "failed", "%s: meshed: %s" % (what, a)
    assert a.get("cause") == "geometry", "%s: %s" % (what, a)
    assert a.get("reason"), "%s: no reason: %s" % (what, a)


# ---- cases ----

def case_plain_gmsh_really_does_it(s):
    """The payloads are real: the gmsh binary performs every effect (skipped without it)."""
    if not GMSH:
        print("     (no gmsh binary: the effects are not confirmed)")
        return
    for name, build in EFFECTS:
        path = s.write("plain-" + name, build(s))
        subprocess.run([GMSH, "-0", path], cwd=s.dir, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL, timeout=120, env=ENV)
        assert wait_for(lambda: os.path.exists(marker_of(s, name)), 10), \
            "%s: gmsh -0 did not create %s" % (name, marker_of(s, name))
        os.unlink(marker_of(s, name))
    s.kill_processes()


def case_worker_refuses_every_effect(s):
    w = Worker()
    try:
        for name, build in EFFECTS:
            a = w.mesh(s.write(name, build(s)))
            assert_refused(a, name)
            # A shell started in the background would have had ample time by the next answer.
            assert not os.path.exists(marker_of(s, name)), "%s: %s exists: %s" % (
                name, marker_of(s, name), a)
        # The worker is fine afterwards: an innocent geometry meshes.
        a = w.mesh(SQUARE)
        assert a["status"] == "ok", a
        assert not s.processes(), "processes the scripts started: %s" % s.processes()
        for name, _ in EFFECTS:
            assert not os.path.exists(marker_of(s, name)), marker_of(s, name)
    finally:
        w.stop()


def case_systemcall_reason_names_the_sandbox(s):
    w = Worker()
    try:
        a = w.mesh(s.write("macro", macro_call(s)))
    finally:
        w.stop()
    assert_refused(a, "macro")
    assert "sandbox" in a["reason"], a
    # The reason names the user's file, not the worker's private copy.
    assert os.path.join(s.dir, "macro.geo") in a["reason"], a
    assert "/g1/" not in a["reason"], a


def case_deep_nesting_does_not_poison_the_next_geometry(s):
    deep = s.write("deep", "x = %s1%s;\n%s" % ("(" * 200000, ")" * 200000, SQUARE_GEO))
    w = Worker()
    try:
        a = w.mesh(deep)
        assert_refused(a, "deep")
        for _ in range(2):
            b = w.mesh(SQUARE)
            assert b["status"] == "ok", b
            assert b["stats"]["quads"] == 100, b["stats"]
    finally:
        w.stop()


def case_endless_loop_fails_at_the_load_limit(s):
    endless = s.write("endless", "For i In {1:1e12}\nx = i;\nEndFor\n" + SQUARE_GEO)
    w = Worker("--load-timeout-ms", "1500")
    try:
        a = w.mesh(endless, timeout_ms=600000)
        assert a["status"] == "failed" and "load timed out after 1.5 s" in a["reason"], a
        # The cause follows from the CPU the load really got (the machine may be loaded).
        m = re.search(r"\(cpu (\d+) ms, wall (\d+) ms\)", a["reason"])
        assert m, a
        cpu, wall = int(m.group(1)), int(m.group(2))
        assert wall >= 1500, a
        assert a["cause"] == ("geometry" if cpu >= 750 else "environment"), a
        b = w.mesh(SQUARE)
        assert b["status"] == "ok", b
    finally:
        w.stop()


def case_recursive_macro_fails_at_the_memory_limit(s):
    # Each call doubles a string: the load grows until the memory limit stops it.
    rec = s.write("recursive", "s = \"%s\";\nMacro R\ns = StrCat(s, s);\nCall R;\nReturn\n"
                  "Call R;\n%s" % ("A" * 100, SQUARE_GEO))
    w = Worker("--load-timeout-ms", "600000")
    try:
        a = w.mesh(rec, memory_limit=64 << 20)
        assert_refused(a, "recursive")
        assert "load exceeded the memory limit (64 MiB)" in a["reason"], a
        b = w.mesh(SQUARE, memory_limit=64 << 20)
        assert b["status"] == "ok", b
    finally:
        w.stop()


def case_daemon_submit_of_check_bypasses(s):
    """The two shapes that got past the submit check: refused at submit or failed in the
    sandbox; either way no marker and no process."""
    d = Daemon()
    try:
        d.start()
        c = d.client()
        for name, build in (("if", if_endif), ("long", long_string)):
            spec = {"project": "hostile", "geometry": {"format": "geo", "content": build(s)},
                    "metric": {"size": 0.1},
                    "variables": [{"name": "Mesh.MeshSizeFactor", "min": 0.5, "max": 2.0}],
                    "ga": {"preset": "fast", "overrides": {"initial_population": 4,
                                                           "population": 2,
                                                           "max_iterations": 4}}}
            r = c.call("job.submit", spec)
            if "error" in r:
                assert r["error"].get("message"), r
            else:
                job = r["result"]["job"]
                progress, done = c.wait_done(job)
                # Every evaluation fails (the geometry cannot be loaded), each with a reason,
                # and the job has no result.
                assert done["state"] == "failed", done
                evals = [p for p in progress if "status" in p]
                assert evals, progress
                for p in evals:
                    assert p["status"] == "failed" and p.get("reason"), p
                if name == "if":
                    assert "sandbox" in evals[0]["reason"], evals[0]
            assert not os.path.exists(marker_of(s, name)), "%s: %s exists" % (
                name, marker_of(s, name))
        assert not s.processes(), "processes the scripts started: %s" % s.processes()
    except Exception:
        print(d.tail())
        raise
    finally:
        d.cleanup()


def status_of(pid):
    fields = {}
    try:
        for line in open("/proc/%d/status" % pid):
            k, _, v = line.partition(":")
            fields[k] = v.split()
    except OSError:
        pass
    return fields


def descendants(pid):
    kids, todo = [], [pid]
    while todo:
        p = todo.pop()
        try:
            with open("/proc/%d/task/%d/children" % (p, p)) as f:
                found = [int(x) for x in f.read().split()]
        except OSError:
            found = []
        kids += found
        todo += found
    return kids


def case_geometry_process_is_confined(s):
    """While a geometry loads, its process is another user (when the worker is root), has
    no_new_privs and a seccomp filter; the worker itself keeps its own."""
    endless = s.write("endless", "For i In {1:1e12}\nx = i;\nEndFor\n" + SQUARE_GEO)
    w = Worker("--load-timeout-ms", "600000")
    try:
        w.send(endless)
        seen = None

        def confined():
            nonlocal seen
            for k in descendants(w.proc.pid):
                st = status_of(k)
                if st.get("Seccomp") == ["2"]:
                    seen = st
                    return True
            return False
        assert wait_for(confined, 120), "no sandboxed geometry process under the worker"
        assert seen["NoNewPrivs"] == ["1"], seen
        if os.geteuid() == 0:
            assert seen["Uid"][0] != "0" and seen["Uid"][1] != "0", seen["Uid"]
            assert seen["Gid"][0] != "0", seen["Gid"]
            assert seen.get("Groups", []) == [], seen.get("Groups")
        me = status_of(w.proc.pid)
        assert me["Seccomp"] == ["0"], "the worker itself is not the sandbox: %s" % me
    finally:
        w.proc.kill()
        w.stop()


def case_killed_worker_takes_its_geometry_process_along(s):
    """A worker killed from outside while a geometry loads takes the geometry's process with
    it: that process runs as another user, and a change of user clears the parent-death
    signal, so an endless script would otherwise spin on for good."""
    endless = s.write("endless", "For i In {1:1e12}\nx = i;\nEndFor\n" + SQUARE_GEO)
    w = Worker("--load-timeout-ms", "600000")
    kids = []
    try:
        w.send(endless)

        def loading():
            kids[:] = [k for k in descendants(w.proc.pid)
                       if status_of(k).get("Seccomp") == ["2"]]
            return bool(kids)
        assert wait_for(loading, 120), "no geometry process under the worker"
    finally:
        w.proc.kill()
        w.stop()

    def gone():
        return not any(os.path.exists("/proc/%d" % k) and status_of(k).get("State", ["Z"])[0]
                       not in ("Z", "X") for k in kids)
    alive = not wait_for(gone, 60)
    for k in kids:  # do not leave it spinning for the tests after this one
        try:
            os.kill(k, signal.SIGKILL)
        except OSError:
            pass
    assert not alive, "geometry processes %s outlived their killed worker" % kids


def case_exec_adapter_mesher_runs_no_other_program(s):
    """The exec adapter's mesher (the gmsh binary) may run exactly itself: a SystemCall inside
    the geometry it meshes is stopped (its registry entry has no .geo check here)."""
    if not GMSH:
        print("     (no gmsh binary: the exec adapter has nothing to run)")
        return
    cfg = json.load(open(os.path.join(ROOT, "adapters", "examples", "gmsh-exec.json")))
    cfg["geo_check"] = False
    path = os.path.join(s.dir, "exec.json")
    with open(path, "w") as f:
        json.dump(cfg, f)
    w = Worker("--config", path, binary=EXEC_WORKER)
    try:
        a = w.mesh(s.write("exec-macro", macro_call(s)))
        assert_refused(a, "exec")
        assert "sandbox" in a["reason"], a
        assert not os.path.exists(marker_of(s, "macro")), marker_of(s, "macro")
        b = w.mesh(SQUARE)
        assert b["status"] == "ok", b
        assert not s.processes(), s.processes()
    finally:
        w.stop()


def external_process_field(s):
    # A size field whose value comes from a program: Gmsh starts it when it meshes.
    return "%sField[1] = ExternalProcess;\nField[1].CommandLine = \"sh -c '%s'\";\n" \
        "Background Field = 1;\n" % (SQUARE_GEO, "touch " + s.marker("extproc"))


def case_external_process_field_is_refused_and_stopped(s):
    """Field[n] = ExternalProcess runs its CommandLine when Gmsh meshes (confirmed with plain
    `gmsh -2`): the submit check refuses it naming the field, and the worker, which runs no
    check, has the sandbox stop it."""
    path = s.write("extproc", external_process_field(s))
    if GMSH:
        try:
            subprocess.run([GMSH, "-2", path, "-o", os.path.join(s.dir, "x.msh")], cwd=s.dir,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=5,
                           env=ENV)
        except subprocess.TimeoutExpired:
            pass  # Gmsh waits for the program's answers; the effect is what counts
        assert wait_for(lambda: os.path.exists(s.marker("extproc")), 10), \
            "gmsh -2 did not create %s" % s.marker("extproc")
        os.unlink(s.marker("extproc"))
        s.kill_processes()
    w = Worker()
    try:
        a = w.mesh(path)
        assert a["status"] == "failed" and "sandbox" in a.get("reason", ""), a
        assert not os.path.exists(s.marker("extproc")), a
        assert w.mesh(SQUARE)["status"] == "ok"
    finally:
        w.stop()
    d = Daemon()
    try:
        d.start()
        e = d.client().error("job.submit", {"geometry": {"format": "geo",
                                                          "content": external_process_field(s)},
                                             "metric": {"size": 0.1}})
        assert e["code"] == -32005 and "ExternalProcess as a size field runs a program" in \
            e["message"], e
    finally:
        d.cleanup()
    assert not os.path.exists(s.marker("extproc"))
    assert not s.processes(), s.processes()


def case_the_default_daemon_gives_its_workers_a_memory_limit(s):
    """A script the check cannot judge may still allocate without bound: a macro that doubles
    a string and calls itself passes the check (it is ordinary syntax) and, without a memory
    limit, takes the machine's memory within its load time (case_recursive_macro_fails_at_the_
    memory_limit shows the limit stopping it). So a daemon with no registry starts its workers
    with one: 2 GiB, or less, so that all of them take at most half the memory."""
    d = Daemon()
    try:
        d.start()
        seen = {}
        def started():
            for k in descendants(d.proc.pid):
                try:
                    argv = open("/proc/%d/cmdline" % k, "rb").read().split(b"\0")
                except OSError:
                    continue
                if argv and os.path.basename(argv[0]).startswith(b"meshtune-worker-") and \
                        b"--geometry-process" not in argv:
                    seen[k] = argv
            return bool(seen)
        assert wait_for(started, 60), "no workers under the daemon"
        total = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        for k, argv in seen.items():
            assert b"--memory-limit" in argv, argv
            limit = int(argv[argv.index(b"--memory-limit") + 1])
            assert 0 < limit <= 2 << 30 and limit <= total // 2, argv
    finally:
        d.cleanup()


CASES = [case_geometry_process_is_confined, case_killed_worker_takes_its_geometry_process_along,
         case_exec_adapter_mesher_runs_no_other_program,
         case_plain_gmsh_really_does_it, case_worker_refuses_every_effect,
         case_systemcall_reason_names_the_sandbox,
         case_deep_nesting_does_not_poison_the_next_geometry,
         case_endless_loop_fails_at_the_load_limit,
         case_recursive_macro_fails_at_the_memory_limit,
         case_daemon_submit_of_check_bypasses,
         case_external_process_field_is_refused_and_stopped,
         case_the_default_daemon_gives_its_workers_a_memory_limit]


def main():
    return run_each("hostile", CASES, sys.argv[1:], Scene, Scene.cleanup)


if __name__ == "__main__":
    sys.exit(main())
