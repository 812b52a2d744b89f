#!/usr/bin/env python3
"""Integration test of the metric's defaults through the daemon (daemon_test.py's Daemon, real
gmsh workers, the real store): a job with a size gets the 1.5 S oversize limit in its resolved
spec, the worker's statistics carry the feature resolution counts (version 2), and stored rows
of an older statistics version are re-meshed and replaced rather than re-scored. Prints one line
per case and "metric: N passed, M failed" (scripts/run-tests adds it up).
"""
import json
import os
import sqlite3
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from daemon_test import FILLET, SMALL, VARIABLES, Daemon, run_cases  # noqa: E402


def spec(**metric):
    m = {"size": 0.1}
    m.update(metric)
    return {"project": "metric", "geometry": {"format": "geo", "content": open(FILLET).read()},
            "variables": VARIABLES, "metric": m,
            "ga": {"preset": "fast", "overrides": SMALL}, "seed": 5}


def db(d):
    return sqlite3.connect(os.path.join(d.state, "meshtuned.db"), timeout=30)


def case_size_gets_oversize_limit_in_spec(d):
    c = d.client()
    job = c.result("job.submit", spec())["job"]
    m = c.result("job.get", {"job": job})["spec"]["metric"]
    assert abs(m["max_edge"] - 0.15) < 1e-12, m
    assert m["max_span_deg"] == 22.5, m
    off = c.result("job.submit", spec(max_edge=None))["job"]
    assert c.result("job.get", {"job": off})["spec"]["metric"]["max_edge"] is None
    rel = c.result("job.submit", spec(max_edge={"relative": 2}))["job"]
    assert abs(c.result("job.get", {"job": rel})["spec"]["metric"]["max_edge"] - 0.2) < 1e-12
    err = c.error("job.submit", spec(max_edge={"relative": 0}))
    assert "max_edge" in err["message"], err
    for j in (job, off, rel):
        c.wait_done(j)


def case_old_stats_rows_are_remeshed_and_replaced(d):
    c = d.client()
    job = c.result("job.submit", spec())["job"]
    c.wait_done(job)
    first = c.result("job.result", {"job": job})
    assert first["meshes"] > 0, first
    with db(d) as con:
        rows = con.execute("SELECT stats FROM evaluations WHERE status = 'ok'").fetchall()
        assert rows, "no stored evaluations"
        for (s,) in rows:
            st = json.loads(s)
            assert st["version"] == 2 and st["curves"]["curves"] == 3, st
            assert st["curves"]["exact"] == st["curves"]["edges"], st["curves"]
        # What a daemon before the feature resolution term stored: no version, no curves.
        con.execute("UPDATE evaluations SET stats = json_remove(stats, '$.version', '$.curves')"
                    " WHERE status = 'ok'")
        n_old = con.execute("SELECT count(*) FROM evaluations WHERE status = 'ok'").fetchone()[0]
        n_rows = con.execute("SELECT count(*) FROM evaluations").fetchone()[0]
    # The same job again: every old row is a miss, meshed again, and replaced in place.
    job2 = c.result("job.submit", spec())["job"]
    c.wait_done(job2)
    second = c.result("job.result", {"job": job2})
    assert second["meshes"] > 0, second
    assert abs(second["best"]["score"] - first["best"]["score"]) < 1e-9, (first["best"],
                                                                        second["best"])
    with db(d) as con:
        left = con.execute("SELECT count(*) FROM evaluations WHERE status = 'ok' AND"
                           " json_extract(stats, '$.version') IS NULL").fetchone()[0]
        total = con.execute("SELECT count(*) FROM evaluations").fetchone()[0]
    assert left == 0, "%d of %d old rows kept" % (left, n_old)
    assert total == n_rows, "rows were added (%d -> %d), not replaced" % (n_rows, total)
    # And now they are current: a third run meshes nothing.
    job3 = c.result("job.submit", spec())["job"]
    c.wait_done(job3)
    third = c.result("job.result", {"job": job3})
    assert third["meshes"] == 0, third


SLOT = os.path.join(os.path.dirname(FILLET), "..", "tests", "data", "fir_slot.geo")


def case_defaults_keep_the_slot_fillets(d):
    """The fir-tree slot at S = 0.25 (fillets of radius 0.12-0.2): under the paper's weights the
    best mesh cuts every fillet with 45-degree edges; under the default weights it is all-quad,
    follows every fillet within 22.5 degrees and keeps its edges near the 1.5 S limit."""
    c = d.client()
    base = {"project": "metric", "geometry": {"format": "geo", "content": open(SLOT).read()},
            "variables": VARIABLES, "ga": {"preset": "fast", "overrides": SMALL}, "seed": 1}
    jobs = {}
    for w in ("paper", "default"):
        jobs[w] = c.result("job.submit", dict(base, metric={"size": 0.25, "weights": w}))["job"]
    best = {}
    for w, j in jobs.items():
        c.wait_done(j)
        best[w] = c.result("job.result", {"job": j})["best"]["breakdown"]
    p, b = best["paper"], best["default"]
    assert p["curves"]["over"] > 0, p["curves"]
    assert b["triangles"] == 0 and b["quads"] > 0, b
    assert b["curves"]["curves"] == 6 and b["curves"]["over"] == 0, b["curves"]
    assert b["curves"]["exact"] == b["curves"]["edges"], b["curves"]
    assert b["oversize"] <= 0.01 and b["longest_edge"] <= 1.6 * 0.25, b


CASES = [case_size_gets_oversize_limit_in_spec, case_old_stats_rows_are_remeshed_and_replaced,
         case_defaults_keep_the_slot_fillets]


def main():
    return run_cases("metric", CASES, sys.argv[1:])


if __name__ == "__main__":
    sys.exit(main())
