#!/usr/bin/env python3
"""Integration tests of the daemon's optimizer integration: the real daemon (daemon_test.py's
Daemon) with real gmsh workers and a real store. Checks that a job never evaluates more than its
max_iterations and meshes the mesher's defaults once, that a job learns from the store's
history of its geometry (job.get's "observed"), that warm_start seeds the first generation
with an earlier job's best, that a guided job meshes the adapter's start designs there, and
that a job killed with SIGKILL resumes to the same result.
Prints one line per case and "optimizer: N passed, M failed" (scripts/run-tests adds it up).
Usage: optimizer_test.py [CASE...]   (BUILD selects the build directory, default "build")
"""
import json
import os
import sqlite3
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from daemon_test import FILLET, ROOT, Daemon, kill9_during, run_cases, run_to_end  # noqa: E402

SQUARE_IN2D = os.path.join(ROOT, "tests", "data", "square.in2d")

# Absolute variables whose mesher defaults lie inside their ranges, so the reference mesh (the
# mesher's defaults) and the GA's seeded individual are the same parameter set. Algorithm 9 is
# left out: its mesh depends on heap addresses (README, "same parameters, same mesh").
VARIABLES = [
    {"name": "Mesh.MeshSizeFactor", "min": 0.5, "max": 2.0},
    {"name": "Mesh.MeshSizeFromCurvature", "min": 0, "max": 12},
    {"name": "Mesh.Algorithm", "values": [1, 2, 5, 6]},
    {"name": "Mesh.RecombineAll"},
    {"name": "Mesh.Smoothing", "min": 0, "max": 10},
]
# 25 is not a generation boundary (10 + 6 + 6 = 22, then 3 of the next 6): the GA alone would
# overshoot to 28.
GA = {"preset": "fast", "overrides": {"initial_population": 10, "population": 6,
                                      "max_iterations": 25}}


def spec(**over):
    s = {"project": "opt", "geometry": {"format": "geo", "content": open(FILLET).read()},
         "variables": VARIABLES, "metric": {"size": 0.1}, "ga": GA, "seed": 5}
    s.update(over)
    return s


def history(c, limit=10000):
    return c.result("history.query", {"geometry": {"format": "geo",
                                                   "content": open(FILLET).read()},
                                      "metric": {"size": 0.1}, "limit": limit,
                                      "order": "time"})["evaluations"]


def default_params(c, job):
    """The resolved parameters of the job's reference (the mesher's defaults)."""
    res = c.result("job.result", {"job": job})
    return res["default"]["params"]


# ---- cases ----

def case_max_iterations_exact_and_defaults_meshed_once(d):
    c = d.client()
    job = c.result("job.submit", spec())["job"]
    progress, done = c.wait_done(job)
    assert done["state"] == "done", done
    rows = history(c)
    mine = [r for r in rows if r.get("first_job") == job]
    # A fresh store: every evaluation of the job was meshed by it, and the limit is exact.
    assert len(mine) == 25, "max_iterations 25, %d meshes" % len(mine)
    assert len(rows) == 25, len(rows)
    assert done["stop_reason"] == "max_iterations", done
    dflt = default_params(c, job)
    same = [r for r in rows if r["params"] == dflt]
    assert len(same) == 1, "the defaults were meshed %d times" % len(same)
    res = c.result("job.result", {"job": job})
    assert res["meshes"] == 25, res["meshes"]
    # The seeded defaults were told to the GA from the reference: the last progress counts 25
    # evaluations, the reference included.
    assert progress[-1]["evaluations"] == 25, progress[-1]
    # With a relative variable the seed (the target size) is not the reference (the mesher's
    # own default), which is then one of the 25 itself: here found in the store (the first
    # job meshed it), so 24 meshes.
    rel = [{"name": "Mesh.MeshSizeMax", "relative": True, "min": 0.67, "max": 1.5}] + VARIABLES
    job2 = c.result("job.submit", spec(variables=rel, seed=9))["job"]
    _, done2 = c.wait_done(job2)
    assert done2["state"] == "done" and done2["stop_reason"] == "max_iterations", done2
    mine2 = [r for r in history(c) if r.get("first_job") == job2]
    res2 = c.result("job.result", {"job": job2})
    assert len(mine2) == 24 and res2["meshes"] == 24 and res2["cached"] == 1, \
        (len(mine2), res2["meshes"], res2["cached"])


def in_space(params, variables):
    """Whether stored (resolved) parameters lie inside a job's variables, as the daemon decides
    what a job learns from (the fixed parameters are the same in every job here)."""
    for v in variables:
        x = params[v["name"]]
        if "values" in v:
            if x not in v["values"]:
                return False
        elif "min" in v and not (v["min"] <= x <= v["max"]):
            return False
    return True


def case_second_job_observes_the_first(d):
    c = d.client()
    first = c.result("job.submit", spec())["job"]
    c.wait_done(first)
    known = history(c)
    assert len(known) == 25, len(known)
    # Another seed: its own job, which learns from every evaluation of the first.
    second = c.result("job.submit", spec(seed=6))["job"]
    _, done = c.wait_done(second)
    assert done["state"] == "done", done
    got = c.result("job.get", {"job": second})
    assert got["progress"]["observed"] == 25, got["progress"]
    assert "learnt from 25 stored evaluations" in d.cli("status", str(second)).stdout
    # Nothing known is meshed again: every mesh of the second job is a new store row.
    res = c.result("job.result", {"job": second})
    rows = history(c)
    new = [r for r in rows if r.get("first_job") == second]
    assert res["meshes"] == len(new), (res["meshes"], len(new))
    assert len(new) <= 25, len(new)
    # A narrower space learns only what lies inside it.
    narrow = [dict(v) for v in VARIABLES]
    narrow[4] = {"name": "Mesh.Smoothing", "min": 0, "max": 4}
    narrow[2] = {"name": "Mesh.Algorithm", "values": [5, 6]}
    want = sum(1 for r in rows if in_space(r["params"], narrow))
    assert 0 < want < len(rows), (want, len(rows))
    third = c.result("job.submit", spec(seed=7, variables=narrow))["job"]
    c.wait_done(third)
    got = c.result("job.get", {"job": third})
    assert got["progress"]["observed"] == want, (got["progress"], want)
    # The first job learnt nothing (an empty store), and says so.
    assert c.result("job.get", {"job": first})["progress"]["observed"] == 0


def case_warm_start_seeds_the_first_generation(d):
    c = d.client()
    first = c.result("job.submit", spec())["job"]
    c.wait_done(first)
    best = c.result("job.result", {"job": first})["best"]["params"]
    # The next variant of the part: another geometry (another hash), started from the best of
    # the first.
    variant = open(FILLET).read() + "\n// variant 2\n"
    s = spec(warm_start=[first], seed=11)
    s["geometry"] = {"format": "geo", "content": variant}
    second = c.result("job.submit", s)["job"]
    progress, done = c.wait_done(second)
    assert done["state"] == "done", done
    gen1 = [p["params"] for p in progress if p["generation"] == 1]
    assert best in gen1, "the first job's best %s is not in generation 1: %s" % (best, gen1)
    assert c.result("job.get", {"job": second})["spec"]["warm_start"] == [first]
    # Without the warm start the same job does not propose it (seed 11 is not special).
    s2 = dict(s, warm_start=[], project="other")
    third = c.result("job.submit", s2)["job"]
    progress, _ = c.wait_done(third)
    assert best not in [p["params"] for p in progress if p["generation"] == 1]
    # Refusals name the field.
    e = c.error("job.submit", spec(warm_start=[9999]))
    assert e["code"] == -32602 and "params.warm_start[0]: no job 9999" in e["message"], e
    assert e.get("data", {}).get("field") == "params.warm_start[0]", e
    running = c.result("job.submit", spec(seed=12))["job"]
    e = c.error("job.submit", spec(warm_start=[first, running]))
    assert e["code"] == -32602 and "params.warm_start[1]" in e["message"] and \
        "still" in e["message"], e
    c.result("job.cancel", {"job": running})
    ng = c.result("job.submit", {"project": "opt", "adapter": "netgen",
                                 "geometry": {"format": "in2d", "content": open(SQUARE_IN2D).read()},
                                 "ga": {"preset": "fast", "overrides": {"max_iterations": 3}}})["job"]
    c.wait_done(ng)
    e = c.error("job.submit", spec(warm_start=[ng]))
    assert e["code"] == -32602 and "used adapter 'netgen', this job 'gmsh'" in e["message"], e
    # The client: --warm-start JOB, repeatable.
    r = d.cli("submit", FILLET, "--var", "Mesh.MeshSizeFactor=0.5:2", "--size", "0.1",
              "--warm-start", str(first), "--warm-start", str(second), "--json")
    job = json.loads(r.stdout)["job"]
    assert c.result("job.get", {"job": job})["spec"]["warm_start"] == [first, second]
    c.result("job.cancel", {"job": job})
    r = d.cli("submit", FILLET, "--warm-start", "0", check=False)
    assert r.returncode == 1 and "--warm-start" in r.stderr, (r.returncode, r.stderr)


def case_starts_follow_the_defaults_in_a_guided_jobs_first_generation(d):
    """The gmsh adapter's start designs (adapters.list) are the resolved spec's "starts" of a
    guided job, which meshes each of them in generation 1, relative sizes against its own S;
    a paper preset and --no-starts get none; a given start is checked like "fixed"."""
    c = d.client()
    ads = {a["name"]: a for a in c.result("adapters.list")["adapters"]}
    starts = ads["gmsh"]["starts"]
    assert len(starts) == 4 and ads["netgen"]["starts"] == [], (starts, ads["netgen"])
    out = d.cli("adapters").stdout
    assert "  start 1: Mesh.Algorithm=9 " in out and "Mesh.MeshSizeMax=1.324S" in out, out
    assert "start 5:" not in out, out
    guided = {"project": "starts", "geometry": {"format": "geo", "content": open(FILLET).read()},
              "metric": {"size": 0.1}, "seed": 3,
              "ga": {"preset": "guided", "overrides": {"max_iterations": 8}}}
    job = c.result("job.submit", guided)["job"]
    progress, done = c.wait_done(job)
    assert done["state"] == "done", done
    assert c.result("job.get", {"job": job})["spec"]["starts"] == starts
    gen1 = [p["params"] for p in progress if p["generation"] == 1]
    for i, st in enumerate(starts):
        want = {k: (v["relative"] * 0.1 if isinstance(v, dict) else v) for k, v in st.items()}
        assert any(all(abs(p[k] - x) <= 1e-9 * max(1, abs(x)) for k, x in want.items())
                   for p in gen1), "start %d %s is not in generation 1: %s" % (i, want, gen1)
    fast = c.result("job.submit", dict(guided, ga={"preset": "fast"}))["job"]
    assert c.result("job.get", {"job": fast})["spec"]["starts"] == []
    c.result("job.cancel", {"job": fast})
    r = d.cli("submit", FILLET, "--size", "0.1", "--no-starts", "--json")
    off = json.loads(r.stdout)["job"]
    assert c.result("job.get", {"job": off})["spec"]["starts"] == []
    c.result("job.cancel", {"job": off})
    e = c.error("job.submit", dict(guided, starts=[{}, {"Mesh.Algorithm": 4}]))
    assert e["code"] == -32602 and \
        "params.starts[1].Mesh.Algorithm: 4 is not one of its values" in e["message"], e
    assert e.get("data", {}).get("field") == "params.starts[1].Mesh.Algorithm", e


def case_kill9_resume_with_history_same_result(d):
    """A job that learnt from the history, killed with SIGKILL in its first generation (before
    any checkpoint) and resumed, ends as the same job uninterrupted."""
    ref_d = Daemon().start()
    try:
        run_to_end(ref_d, spec())
        ref = run_to_end(ref_d, spec(seed=8))
        ref_observed = ref_d.client().result("job.get", {"job": 2})["progress"]["observed"]
    finally:
        ref_d.cleanup()
    assert ref_observed == 25, ref_observed
    run_to_end(d, spec())
    c = d.client()
    job = c.result("job.submit", spec(seed=8))["job"]
    c = kill9_during(d, c, job, 4)
    prog = c.result("job.get", {"job": job})
    if prog["state"] != "done":
        c.wait_done(job)
    res = c.result("job.result", {"job": job})
    assert res["best"]["params"] == ref["best"]["params"], (res["best"], ref["best"])
    assert abs(res["best"]["score"] - ref["best"]["score"]) < 1e-12
    assert res["meshes"] == ref["meshes"], (res["meshes"], ref["meshes"])
    assert c.result("job.get", {"job": job})["progress"]["observed"] == ref_observed
    assert "resumed" in d.tail()


def stored_checkpoint(d, job):
    """The job's checkpoint as the store holds it: the GA state's row, the history length it
    counts, and the history entries stored apart, in order."""
    db = sqlite3.connect(os.path.join(d.state, "meshtuned.db"))
    try:
        head, n = db.execute("SELECT checkpoint, checkpoint_history FROM jobs WHERE id = ?",
                             (job,)).fetchone()
        rows = db.execute("SELECT seq, entry FROM job_ga_history WHERE job_id = ? ORDER BY seq",
                          (job,)).fetchall()
    finally:
        db.close()
    assert [seq for seq, _ in rows] == list(range(len(rows))), "a gap in the stored history"
    return (json.loads(head) if head else None), n, [json.loads(e) for _, e in rows]


def inline_the_history(d, job):
    """Rewrites the stopped daemon's checkpoint of `job` as one written before the history was
    stored apart: the whole GA state in the job row, no history rows."""
    head, n, entries = stored_checkpoint(d, job)
    assert head and n == len(entries) == head["history_length"], (n, len(entries))
    del head["history_length"]
    head["history"] = entries
    db = sqlite3.connect(os.path.join(d.state, "meshtuned.db"))
    try:
        db.execute("UPDATE jobs SET checkpoint = ?, checkpoint_history = 0 WHERE id = ?",
                   (json.dumps(head, separators=(",", ":")), job))
        db.execute("DELETE FROM job_ga_history WHERE job_id = ?", (job,))
        db.commit()
    finally:
        db.close()


def case_kill9_thrice_and_an_inline_checkpoint_resume_to_the_same_result(d):
    """A job that learnt from the history, killed with SIGKILL three times after checkpoints,
    the last time restarted from its checkpoint rewritten with the history inline (as
    checkpoints were stored before the history had rows of its own), ends as the same job
    uninterrupted.
    Its checkpoint row holds the GA state without the history, whose entries, observations
    included, are rows counted by the row."""
    ref_d = Daemon().start()
    try:
        run_to_end(ref_d, spec())
        ref = run_to_end(ref_d, spec(seed=9))
    finally:
        ref_d.cleanup()
    run_to_end(d, spec())
    c = d.client()
    job = c.result("job.submit", spec(seed=9))["job"]
    c = kill9_during(d, c, job, 13)  # into generation 2: generation 1 is checkpointed
    head, n, entries = stored_checkpoint(d, job)
    assert head is not None and "history" not in head, head
    assert head["history_length"] == n == len(entries) >= 10, (n, len(entries))
    assert any(e.get("observed") for e in entries), "no observation among the entries"
    c = kill9_during(d, c, job, 5)
    assert c.result("job.get", {"job": job})["state"] != "done"
    c = kill9_during(d, c, job, 3, between=lambda: inline_the_history(d, job))
    assert d.tail().count("resumed (from its last checkpoint)") == 3, d.tail()
    if c.result("job.get", {"job": job})["state"] != "done":
        c.wait_done(job)
    res = c.result("job.result", {"job": job})
    assert res["best"]["params"] == ref["best"]["params"], (res["best"], ref["best"])
    assert abs(res["best"]["score"] - ref["best"]["score"]) < 1e-12
    assert res["meshes"] == ref["meshes"], (res["meshes"], ref["meshes"])
    head, n, entries = stored_checkpoint(d, job)
    assert "history" not in head and head["history_length"] == n == len(entries), n
    assert "resumed" in d.tail()


CASES = [
    case_max_iterations_exact_and_defaults_meshed_once,
    case_second_job_observes_the_first,
    case_warm_start_seeds_the_first_generation,
    case_starts_follow_the_defaults_in_a_guided_jobs_first_generation,
    case_kill9_resume_with_history_same_result,
    case_kill9_thrice_and_an_inline_checkpoint_resume_to_the_same_result,
]


def main():
    return run_cases("optimizer", CASES, sys.argv[1:])


if __name__ == "__main__":
    sys.exit(main())
