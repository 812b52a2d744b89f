#!/usr/bin/env python3
"""bench/bench_slurm.py: the price of the Slurm launcher. Runs the same optimization (data/fillet.geo,
the "medium" GA preset, seed 7) through a real meshtuned twice on the local host: once with 2 local
gmsh workers, once with 2 workers started as `srun` job steps on the single-node cluster of
scripts/slurm-local (geometry shipped over the pipe, meshes returned inline, as on a real
multi-node cluster). Prints meshes per second for each and the ratio slurm/local.

Needs root (it starts the local cluster and stops it again). Not run by `make bench`, whose
benchmarks need no services: run `python3 bench/bench_slurm.py` (BUILD=build by default).
"""
import os
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tests", "integration"))
import daemon_test as dt  # noqa: E402
import slurm_test as st  # noqa: E402

ROUNDS = int(os.environ.get("BENCH_SLURM_ROUNDS", "2"))


def one_run(reg):
    d = dt.Daemon(extra=["--adapters", reg]).start()
    try:
        if "srun" in open(reg).read():
            st.wait_steps(2)
        else:
            time.sleep(0.5)  # both local workers up
        c = d.client()
        t0 = time.time()
        job = c.result("job.submit", dt.fillet_spec(seed=7, ga={"preset": "medium"}))["job"]
        _, done = c.wait_done(job, timeout=600)
        wall = time.time() - t0
        assert done["state"] == "done", done
        res = c.result("job.result", {"job": job})
        return res["meshes"], wall, res["best"]["score"]
    finally:
        d.cleanup()


def main():
    if os.geteuid() != 0:
        print("bench_slurm: needs root (scripts/slurm-local)")
        return 1
    r = subprocess.run([st.SLURM_LOCAL, "start"], capture_output=True, text=True)
    if r.returncode != 0:
        print("bench_slurm: slurm-local start failed: " + r.stdout + r.stderr)
        return 1
    dt.ENV["SLURM_CONF"] = [l.split("=", 1)[1] for l in r.stdout.splitlines()
                            if l.startswith("export SLURM_CONF=")][0]
    tmp = tempfile.mkdtemp(prefix="bench-slurm-")
    try:
        local = st.registry(os.path.join(tmp, "local.json"))
        srun = st.registry(os.path.join(tmp, "srun.json"), st.SRUN)
        rates = {"local": [], "slurm": []}
        scores = set()
        for _ in range(ROUNDS):
            for name, reg in (("local", local), ("slurm", srun)):
                meshes, wall, score = one_run(reg)
                rates[name].append(meshes / wall)
                scores.add(round(score, 12))
                print("  %-5s %4d meshes in %6.2f s  %6.2f meshes/s" %
                      (name, meshes, wall, meshes / wall), flush=True)
        best = {k: max(v) for k, v in rates.items()}
        print("bench_slurm: local %.2f meshes/s, slurm %.2f meshes/s (best of %d, 2 workers, "
              "%d CPUs)" % (best["local"], best["slurm"], ROUNDS, os.cpu_count()))
        print("bench_slurm: ratio slurm/local = %.3f%s" %
              (best["slurm"] / best["local"],
               "" if len(scores) == 1 else "  (WARNING: best scores differ: %s)" % scores))
    finally:
        subprocess.run(["rm", "-rf", tmp])
        if "already running" not in r.stdout:  # leave a cluster we did not start
            subprocess.run([st.SLURM_LOCAL, "stop"], capture_output=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
