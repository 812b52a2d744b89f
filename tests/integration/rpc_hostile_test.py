#!/usr/bin/env python3
"""Hostile clients of the daemon's JSON-RPC port: requests that cost the daemon more than they
cost the client, sent as fast as a client can. Whatever one connection sends, the daemon keeps
answering the others (README, "Safety"), and what it reports stays true.

Prints one line per case and "rpc_hostile: N passed, M failed" (scripts/run-tests adds it up).
Usage: rpc_hostile_test.py [CASE...]   (BUILD selects the build directory, default "build")
"""
import json
import os
import signal
import sqlite3
import subprocess
import sys
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from daemon_test import ENV, SQUARE, Daemon, run_cases  # noqa: E402

# More jobs than one page of the store's lists (STORE_LIST_MAX, daemon/store.h).
MANY_JOBS = 12000

# A client of its own (another process, so that it takes no time from the one that measures)
# that pipelines one request as fast as the daemon takes it and reads every answer.
FLOOD = r"""
import socket, sys, threading, time
s = socket.create_connection(("127.0.0.1", int(sys.argv[1])))
line = sys.argv[2].encode() + b"\n"
end = time.time() + float(sys.argv[3])
def drain():
    try:
        while s.recv(1 << 20):
            pass
    except OSError:
        pass
threading.Thread(target=drain, daemon=True).start()
try:
    while time.time() < end:
        s.sendall(line * 1000)
except OSError:
    pass
"""


def store_many_jobs(d):
    """One real job (submitted and cancelled), then MANY_JOBS copies of its row written into
    the store while the daemon is stopped; the daemon is started again on it."""
    c = d.client()
    spec = {"project": "many", "geometry": {"path": SQUARE, "format": "geo"},
            "metric": {"size": 0.1},
            "variables": [{"name": "Mesh.MeshSizeFactor", "min": 0.5, "max": 2.0}],
            "ga": {"preset": "fast", "overrides": {"max_iterations": 2}}}
    d.stop()
    d.extra = ["--geometry-dir", os.path.dirname(SQUARE)]
    d.start()
    c = d.client()
    job = c.result("job.submit", spec)["job"]
    c.call("job.cancel", {"job": job})
    deadline = time.time() + 120
    while c.result("job.get", {"job": job})["state"] not in ("cancelled", "done", "failed"):
        assert time.time() < deadline, "the job did not end"
        time.sleep(0.1)
    c.close()
    d.stop()
    db = sqlite3.connect(os.path.join(d.state, "meshtuned.db"))
    cols = [r[1] for r in db.execute("PRAGMA table_info(jobs)") if r[1] != "id"]
    state = db.execute("SELECT state FROM jobs WHERE id = ?", (job,)).fetchone()[0]
    db.execute("WITH RECURSIVE n(i) AS (SELECT 1 UNION ALL SELECT i + 1 FROM n WHERE i < ?) "
               "INSERT INTO jobs (%s) SELECT %s FROM jobs, n WHERE jobs.id = ?"
               % (", ".join(cols), ", ".join("jobs." + k for k in cols)), (MANY_JOBS, job))
    db.commit()
    db.close()
    d.start()
    return state


def flood(d, line, seconds):
    return subprocess.Popen([sys.executable, "-c", FLOOD, str(d.port), line, str(seconds)])


def answer_times(d, method, params, n):
    c = d.client()
    times = []
    for _ in range(n):
        t = time.time()
        r = c.call(method, params)
        times.append(time.time() - t)
        assert "result" in r or "error" in r, r
    c.close()
    return sorted(times)


def case_server_info_counts_every_job(d):
    state = store_many_jobs(d)
    jobs = d.client().result("server.info")["jobs"]
    assert jobs[state] == MANY_JOBS + 1, jobs
    assert sum(jobs.values()) == MANY_JOBS + 1, jobs


def case_a_pipelining_connection_does_not_stall_the_others(d):
    """One connection pipelines server.info (a request that reads the store) as fast as it
    can; another connection's job.get is still answered at once. A bound, not a speed
    assertion: before, each of its answers waited 10-25 s behind the flood."""
    store_many_jobs(d)
    line = json.dumps({"jsonrpc": "2.0", "id": 1, "method": "server.info"})
    f = flood(d, line, 30)
    try:
        time.sleep(1)
        times = answer_times(d, "job.get", {"job": 1}, 15)
    finally:
        f.send_signal(signal.SIGKILL)
        f.wait()
    median = times[len(times) // 2]
    assert median < 1.0, "job.get waited %.1f s (median; max %.1f s) behind the flood" % (
        median, times[-1])
    assert d.proc.poll() is None, "the daemon died"


def case_pipelining_connections_share_the_loop(d):
    """Two connections pipeline adapters.list (a few milliseconds of the daemon's time each)
    as fast as they can: a 64 KiB read of them is over a thousand requests, yet another
    connection waits for a share of the loop, not for every request read. A bound, not a
    speed assertion: before, its job.get waited about 0.4 s (median) and up to 1 s."""
    line = json.dumps({"jsonrpc": "2.0", "id": 1, "method": "adapters.list"})
    floods = [flood(d, line, 30) for _ in range(2)]
    try:
        time.sleep(1)
        times = answer_times(d, "job.get", {"job": 1}, 30)
    finally:
        for f in floods:
            f.send_signal(signal.SIGKILL)
            f.wait()
    median = times[len(times) // 2]
    assert median < 0.15, "job.get waited %.2f s (median; max %.2f s) behind the floods" % (
        median, times[-1])


def case_an_area_size_the_model_cannot_take_is_refused_at_submission(d):
    """areas.size divides every curve of an area job as metric.size would: one that makes
    more than 1e8 elements over the model is refused as metric.size is, naming the field.
    Before, 1e-320 was accepted and every area meshed its curves at the most nodes a curve
    may have, each evaluation timing out and retried as an accident."""
    c = d.client()
    geo = {"format": "geo", "content": open(SQUARE).read()}
    for size, what in ((1e-320, "elements, more than the limit of 1e+08"),
                       (1e-5, "elements, more than the limit of 1e+08"),
                       (1e6, "times the bounding box's diagonal")):
        e = c.error("job.submit", {"geometry": geo, "metric": {"size": 0.3},
                                   "areas": {"select": "each", "size": size}})
        assert e["code"] == -32602 and e["message"].startswith("params.areas.size: ") and \
            what in e["message"], e
        assert e["data"]["field"] == "params.areas.size", e
    jobs = c.result("server.info")["jobs"]
    assert sum(jobs.values()) == 0, jobs


def case_an_unauthenticated_connection_is_closed_after_the_auth_timeout(d):
    """On a listener that needs a token, a connection that does not authenticate within
    limits.auth_timeout_ms gets one -32001 line and is closed, so that idle connections of
    someone without the token cannot hold every connection slot (max_connections) for good.
    An authenticated connection may stay idle as long as it likes."""
    token = os.path.join(d.state, "token")
    with open(token, "w") as f:
        f.write("s3cret-token-for-tests-0123456789\n")
    cfg = os.path.join(d.state, "meshtuned.json")
    with open(cfg, "w") as f:
        json.dump({"limits": {"auth_timeout_ms": 500, "max_connections": 8}}, f)
    d.stop()
    d.listen = "0.0.0.0:0"
    d.extra = ["--token-file", token, "--config", cfg]
    d.start()
    good = d.client()
    assert good.result("auth", {"token": "s3cret-token-for-tests-0123456789"})["authenticated"]
    idle = [d.client() for _ in range(7)]  # every other slot
    t = time.time()
    for c in idle:
        m = c.read()
        assert m["error"]["code"] == -32001 and "auth_timeout_ms" in m["error"]["message"], m
        try:
            extra = c.read()
            raise AssertionError("the connection stays open: %s" % extra)
        except (EOFError, ConnectionError):
            pass
        c.close()
    assert time.time() - t < 30, "closed after %.1f s" % (time.time() - t)
    # The slots are free again, and the authenticated connection was left alone.
    time.sleep(0.5)  # the daemon hears of the closes
    late = d.client()
    assert late.result("auth", {"token": "s3cret-token-for-tests-0123456789"})["authenticated"]
    assert late.result("server.info")["name"] == "meshtuned"
    assert good.result("server.info")["limits"]["auth_timeout_ms"] == 500


def peak_rss_kb(pid):
    for line in open("/proc/%d/status" % pid):
        if line.startswith("VmHWM:"):
            return int(line.split()[1])
    return 0


def case_a_request_of_millions_of_json_values_is_refused_before_parsing(d):
    """A request line within max_line (16 MiB) of four million empty arrays made jansson
    build a tree of about 550 MB and held the loop 4.5 s. No request needs more than a few
    thousand JSON values: past 100000 the line is refused unparsed, and the daemon's memory
    stays small."""
    c = d.client()
    before = peak_rss_kb(d.proc.pid)
    for unit in (b"[]", b"{}", b"0", b'"a"'):
        line = (b'{"jsonrpc":"2.0","id":7,"method":"job.submit","params":{"variables":[' +
                b",".join([unit] * 3000000) + b"]}}\n")
        c.send_raw(line)
        m = c.read()
        assert m["error"]["code"] == -32600 and "100000 JSON values" in m["error"]["message"], m
    grown = peak_rss_kb(d.proc.pid) - before
    assert grown < 150000, "the daemon's peak memory grew by %d kB" % grown
    assert c.result("server.info")["name"] == "meshtuned"


def case_a_pipelining_connection_hears_of_the_shutdown(d):
    """A connection whose pipelined requests wait for their turn when the daemon stops still
    gets the -32006 line after the answers it was owed, then the end of the connection."""
    c = d.client()
    line = (json.dumps({"jsonrpc": "2.0", "id": 1, "method": "adapters.list"}) + "\n").encode()
    c.send_raw(line * 3000)
    c.read()  # its requests are being served
    d.proc.send_signal(signal.SIGTERM)
    last = None
    try:
        while True:
            last = c.read()
    except (EOFError, ConnectionError):
        pass
    assert last and last.get("error", {}).get("code") == -32006 and last["id"] is None, last
    assert d.proc.wait(60) == 0


def restart_with_limits(d, **limits):
    """Restarts the daemon with a config file giving these limits."""
    cfg = os.path.join(d.state, "meshtuned.json")
    with open(cfg, "w") as f:
        json.dump({"limits": limits}, f)
    d.stop()
    d.extra = d.extra + ["--config", cfg]
    d.start()


def case_a_slow_reader_is_paused_not_closed(d):
    """A client pipelines requests whose answers together are many times limits.max_output
    and reads none of them for a while: the daemon stops reading its requests instead of
    closing it, and once it reads, every answer arrives, in order, none an error. Meanwhile
    another connection is answered at once. Before, the connection was closed as one that
    does not read its output."""
    # Under AddressSanitizer freed memory is held back (its quarantine) and would count.
    asan = ENV.get("ASAN_OPTIONS")
    ENV["ASAN_OPTIONS"] = (asan + ":" if asan else "") + "quarantine_size_mb=0"
    try:
        restart_with_limits(d, max_output=65536)
    finally:
        if asan is None:
            del ENV["ASAN_OPTIONS"]
        else:
            ENV["ASAN_OPTIONS"] = asan
    slow = d.client()
    one = len(json.dumps(slow.result("adapters.list")))
    n = (32 << 20) // one + 1  # far more than max_output and the sockets' buffers together
    reqs = b"".join((json.dumps({"jsonrpc": "2.0", "id": i, "method": "adapters.list"}) +
                     "\n").encode() for i in range(1, n + 1))
    before = peak_rss_kb(d.proc.pid)
    sender = threading.Thread(target=slow.send_raw, args=(reqs,), daemon=True)
    sender.start()
    time.sleep(2)  # the daemon's buffers and ours are full; it has stopped reading
    times = answer_times(d, "server.info", None, 10)
    assert times[len(times) // 2] < 1.0, "server.info waited %.2f s (median)" % times[5]
    for i in range(1, n + 1):
        m = slow.read()
        assert m.get("id") == i and "result" in m, "answer %d: %s" % (i, str(m)[:300])
    sender.join(30)
    assert not sender.is_alive(), "the requests were not all read"
    grown = peak_rss_kb(d.proc.pid) - before
    assert grown < 16000, "the daemon's peak memory grew by %d kB: it holds the answers" % grown
    assert slow.result("server.info")["limits"]["max_output"] == 65536


def expect_slot_lost(c, what):
    """c reads one -32002 line (id null, data.limit max_connections) whose message says
    `what`, then the end of its connection."""
    m = c.read()
    e = m.get("error", {})
    assert e.get("code") == -32002 and m["id"] is None and what in e["message"] and \
        e["data"]["limit"] == "max_connections" and e["data"]["max"] == 4, m
    try:
        extra = c.read()
        raise AssertionError("the connection stays open: %s" % extra)
    except (EOFError, ConnectionError):
        pass


def case_an_idle_connection_gives_its_slot_to_a_new_one(d):
    """With every slot (limits.max_connections) taken, a new connection takes the slot of the
    connection idle the longest, which is told why before it is closed; one that is not idle
    (a request less than 5 s ago) keeps its slot, and when none is idle the newcomer is
    refused as before. Before, one local process's idle connections kept everyone out."""
    restart_with_limits(d, max_connections=4)
    held = [d.client() for _ in range(4)]
    time.sleep(5.5)
    for c in held[1:]:
        assert c.result("server.info")["name"] == "meshtuned"
    late = d.client()
    assert late.result("server.info")["limits"]["max_connections"] == 4
    expect_slot_lost(held[0], "this connection was idle for 5 s and gives its slot")
    for c in held[1:]:
        assert c.result("server.info")["name"] == "meshtuned"
    refused = d.client()
    m = refused.read()
    assert m["error"]["code"] == -32002 and "too many connections" in m["error"]["message"], m


# Connections of another user (nobody): N of them, each busy (a request every second), until
# its standard input closes; then each prints what it read last.
OTHER_USER = r"""
import encodings.idna, json, os, socket, sys, time  # idna: not readable once nobody
os.setgid(65534)
os.setuid(65534)
conns = [socket.create_connection(("127.0.0.1", int(sys.argv[1]))) for _ in range(int(sys.argv[2]))]
print("ready", flush=True)
os.set_blocking(0, False)
while not sys.stdin.buffer.read(1) == b"":
    for s in conns:
        try:
            s.sendall(b'{"jsonrpc":"2.0","id":1,"method":"server.info"}\n')
        except OSError:
            pass
    time.sleep(1)
for s in conns:
    s.settimeout(1)
    data = b""
    try:
        while True:
            chunk = s.recv(65536)
            if not chunk:
                break
            data += chunk
        print(json.dumps({"closed": True, "last": data.splitlines()[-1].decode()}), flush=True)
    except OSError:
        print(json.dumps({"closed": False}), flush=True)
"""


def case_a_client_holding_more_than_half_the_slots_gives_way(d):
    """One user's connections, busy (not idle), take every slot: another user's new
    connection takes the slot of one of them, which is told why, and the rest of the first
    user's connections stay."""
    restart_with_limits(d, max_connections=4)
    other = subprocess.Popen([sys.executable, "-c", OTHER_USER, str(d.port), "4"],
                             stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert other.stdout.readline().strip() == "ready"
        time.sleep(0.5)
        mine = d.client()
        assert mine.result("server.info")["name"] == "meshtuned"
    finally:
        other.stdin.close()
    ends = [json.loads(other.stdout.readline()) for _ in range(4)]
    other.wait(30)
    lost = [e for e in ends if e["closed"]]
    assert len(lost) == 1, ends
    e = json.loads(lost[0]["last"])["error"]
    assert e["code"] == -32002 and "uid 65534" in e["message"] and \
        "gives its slot to another client's new one" in e["message"], e


CASES = [case_server_info_counts_every_job,
         case_a_pipelining_connection_does_not_stall_the_others,
         case_pipelining_connections_share_the_loop,
         case_an_area_size_the_model_cannot_take_is_refused_at_submission,
         case_an_unauthenticated_connection_is_closed_after_the_auth_timeout,
         case_a_request_of_millions_of_json_values_is_refused_before_parsing,
         case_a_pipelining_connection_hears_of_the_shutdown,
         case_a_slow_reader_is_paused_not_closed,
         case_an_idle_connection_gives_its_slot_to_a_new_one,
         case_a_client_holding_more_than_half_the_slots_gives_way]


def main():
    return run_cases("rpc_hostile", CASES, sys.argv[1:])


if __name__ == "__main__":
    sys.exit(main())
