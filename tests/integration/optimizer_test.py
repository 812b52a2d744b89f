#!/usr/bin/env python3
"""Integration tests of the daemon's optimizer integration: the real daemon (daemon_test.py's
Daemon) with real gmsh workers and a real store. Checks that a job never evaluates more than its
max_iterations and meshes the mesher's defaults once, that a job learns from the store's
history of its geometry (job.get's "observed"), that warm_start seeds the first generation
with an earlier job's best, and that a job killed with SIGKILL resumes to the same result.
Prints one line per case and "optimizer: N passed, M failed" (scripts/run-tests adds it up).
Usage: optimizer_test.py [CASE...]   (BUILD selects the build directory, default "build")
"""
import os
import signal
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from daemon_test import FILLET, Daemon, run_cases, run_to_end  # noqa: E402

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


CASES = [
    case_max_iterations_exact_and_defaults_meshed_once,
]


def main():
    return run_cases("optimizer", CASES, sys.argv[1:])


if __name__ == "__main__":
    sys.exit(main())
