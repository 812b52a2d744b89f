#!/usr/bin/env python3
"""job.get and job.list answer from caches of serialized summaries (daemon/methods_job.c): what
they say must still be what is true now. While a job runs, its progress moves on between
requests; once it ended, job.get says what job.list says; and a job.list and a job.get sent in
one write (answered in one turn of the daemon's loop, with no evaluation in between) agree on
every job, from many connections at once, while jobs run, start and end.
Prints one line per case and "status: N passed, M failed" (scripts/run-tests adds it up).
"""
import json
import os
import socket
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from daemon_test import fillet_spec, run_cases  # noqa: E402

# What job.list and job.get share (job.get adds the spec).
SHARED = ("job", "project", "adapter", "state", "priority", "created_at", "updated_at",
          "stop_reason", "error", "best_score", "progress")


def case_job_get_follows_a_running_job(d):
    c = d.client()
    job = c.result("job.submit", fillet_spec())["job"]
    seen, deadline = [], time.time() + 300
    while time.time() < deadline:
        got = c.result("job.get", {"job": job})
        assert got["job"] == job and "spec" in got, got
        seen.append(got)
        if got["state"] not in ("queued", "running"):
            break
        time.sleep(0.01)
    assert seen[-1]["state"] == "done", seen[-1]
    meshes = [g["progress"]["meshes"] for g in seen if g["state"] == "running"]
    assert meshes == sorted(meshes), "progress went backwards: %s" % meshes
    assert len(set(meshes)) > 1, "job.get never saw the job move on: %s" % meshes
    # Ended: the cached answer is the store's, and stays the same.
    listed = [j for j in c.result("job.list")["jobs"] if j["job"] == job]
    assert len(listed) == 1, listed
    again = c.result("job.get", {"job": job})
    for k in SHARED:
        assert again.get(k) == listed[0].get(k), (k, again.get(k), listed[0].get(k))
    assert again == c.result("job.get", {"job": job})
    assert again["progress"]["meshes"] >= meshes[-1], (again["progress"], meshes[-1])


def pipelined(sock, lines):
    """Sends the lines in one write; returns their answers by id."""
    sock.sendall(b"".join((json.dumps(l) + "\n").encode() for l in lines))
    got, buf = {}, b""
    while len(got) < len(lines):
        chunk = sock.recv(1 << 20)
        if not chunk:
            raise EOFError("connection closed")
        buf += chunk
        while b"\n" in buf:
            line, buf = buf.split(b"\n", 1)
            m = json.loads(line)
            got[m["id"]] = m
    return got


def case_job_list_agrees_with_job_get_under_many_connections(d):
    c = d.client()
    spec = fillet_spec(ga={"preset": "fast", "overrides": {"initial_population": 10,
                                                            "population": 6,
                                                            "max_iterations": 60}})
    jobs = []
    for seed in (3, 4, 5):  # each new job is listed at once, though no listed job changed
        jobs.append(c.result("job.submit", dict(spec, seed=seed))["job"])
        assert [j["job"] for j in c.result("job.list")["jobs"]] == jobs[::-1]
    socks = [socket.create_connection(("127.0.0.1", d.port), timeout=120) for _ in range(24)]
    states, rounds, same_turn, deadline = set(), 0, 0, time.time() + 300
    try:
        while time.time() < deadline:
            for i, s in enumerate(socks):
                job = jobs[i % len(jobs)]
                ans = pipelined(s, [
                    {"jsonrpc": "2.0", "id": 1, "method": "job.list"},
                    {"jsonrpc": "2.0", "id": 2, "method": "job.get", "params": {"job": job}},
                ])
                assert all("result" in a for a in ans.values()), ans
                listed = {j["job"]: j for j in ans[1]["result"]["jobs"]}
                got = ans[2]["result"]
                assert sorted(listed) == sorted(jobs), listed.keys()
                assert list(listed) == sorted(jobs, reverse=True), "not newest first"
                assert "spec" in got and all("spec" not in j for j in listed.values())
                # updated_at aside: job.get makes a running job's summary again when its
                # progress moves, not at each of the store's writes (a checkpoint's time).
                keys = set(SHARED + ("started_at", "finished_at")) - {"updated_at"}
                # A connection's pipelined requests may be served in separate turns of the
                # loop (PROTOCOL.md): answers of different turns (their clocks differ) may
                # see the job move between them, so only what never moves is compared.
                clock = [(a.get("progress") or {}).get("elapsed_s") for a in (listed[job], got)]
                if clock[0] == clock[1]:
                    same_turn += 1
                else:
                    keys = {"job", "project", "adapter", "priority", "created_at"}
                for k in keys:
                    assert listed[job].get(k) == got.get(k), (k, listed[job].get(k), got.get(k))
                states.add(got["state"])
            rounds += 1
            if all(c.result("job.get", {"job": j})["state"] == "done" for j in jobs):
                break
    finally:
        for s in socks:
            s.close()
    assert "running" in states and rounds > 1, (states, rounds)
    assert same_turn > rounds * len(socks) // 2, (same_turn, rounds)
    assert c.result("job.list", {"state": "running"})["jobs"] == []
    done = c.result("job.list", {"state": "done", "limit": 2})["jobs"]
    assert [j["job"] for j in done] == sorted(jobs, reverse=True)[:2], done
    final = {j["job"]: j for j in c.result("job.list")["jobs"]}
    for j in jobs:
        assert final[j]["state"] == "done", final[j]
        got = c.result("job.get", {"job": j})
        for k in SHARED:
            assert final[j].get(k) == got.get(k), (k, final[j].get(k), got.get(k))


def case_job_get_of_a_missing_job(d):
    c = d.client()
    err = c.error("job.get", {"job": 999})
    assert err["code"] == -32003, err
    # Not cached as missing: the error comes again, and nothing else breaks.
    assert c.error("job.get", {"job": 999})["code"] == -32003


CASES = [case_job_get_follows_a_running_job,
         case_job_list_agrees_with_job_get_under_many_connections,
         case_job_get_of_a_missing_job]


def main():
    return run_cases("status", CASES, sys.argv[1:])


if __name__ == "__main__":
    sys.exit(main())
