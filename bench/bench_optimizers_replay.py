#!/usr/bin/python3
"""bench/bench_optimizers_replay.py: screens a change to ga/ in seconds by replaying
meshtune's optimizer against the evaluations bench/bench_optimizers.py has already meshed.

A request is answered by the cached evaluation of the same part with the same categorical
and bool values that is nearest in the normalized reals and integers, with its score and mesh
hash, so plateaus of identical meshes stay plateaus (a request whose combination was never
meshed gets the nearest evaluation of the fewest differing values). It is not Gmsh: what the
replay favours must then be measured with bench/bench_optimizers.py. The replay is cheap
enough for hundreds of seeds, which is what separates a change from the noise of five.

Prints per part, for the GA driver given (BENCH_GA_DRIVER or build/bench/ga_driver), the
median best at 50 over the seeds divided by Optuna TPE's median best at 90, and at 90 divided
by TPE's at 400 (TPE's real runs, from bench_optimizers' --run-cache), the spread at 50 over
groups of five seeds, and the mean of each over the parts. "far" is the share of requests
whose nearest cached evaluation is more than 0.1 away (normalized, or of other categorical
values): there the replay answers for a design it has not seen, and a variant that asks far
from the cache (e.g. corners of the space) is judged on borrowed scores, which have flattered
exploration before (ga/README.md, "The climbed acquisition").

Usage: bench/bench_optimizers_replay.py --cache EVALS.jsonl [--run-cache DIR] [--seeds 100]
       [--first-seed 1] [--parts a,b] [--budget 90] [--overrides JSON]
       [--starts adapter|none|FILE]
Needs numpy (Debian's python3-numpy, which python3-optuna depends on).
"""
import argparse
import json
import math
import os
import statistics
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import bench_optimizers as bo  # noqa: E402  (the space and request helpers, shared)


def to_values(space, params):
    """A worker request's params back to GA values (bo.to_params inverted)."""
    x = []
    for v in space:
        p = params[v["name"]]
        if v["type"] == "categorical":
            x.append(float(v["values"].index(p)))
        elif v["type"] == "bool":
            x.append(1.0 if p else 0.0)
        elif isinstance(p, dict):
            x.append(float(p["relative"]))
        else:
            x.append(float(p))
    return x


class Replay:
    """The cached evaluations of one part, searchable by nearest design."""

    def __init__(self, space, rows):
        self.space = space
        self.cont = [i for i, v in enumerate(space) if v["type"] in ("real", "int")]
        self.disc = [i for i, v in enumerate(space) if v["type"] in ("categorical", "bool")]
        xs = [to_values(space, json.loads(params)) for params, _, _ in rows]
        self.answers = [(score, sha) for _, score, sha in rows]
        self.c = np.array([[self.unit(i, x[i]) for i in self.cont] for x in xs])
        self.d = np.array([[x[i] for i in self.disc] for x in xs])
        self.far = self.asked = 0  # requests answered from afar, requests (see the docstring)

    def unit(self, i, value):
        v = self.space[i]
        return (value - v["min"]) / (v["max"] - v["min"]) if v["max"] > v["min"] else 0.5

    def __call__(self, x):
        q = np.array([self.unit(i, x[i]) for i in self.cont])
        mismatch = (self.d != np.array([x[i] for i in self.disc])).sum(1)
        # a differing categorical costs more than any continuous distance in [0, 1]^n
        dist = ((self.c - q) ** 2).sum(1) + (len(self.cont) + 1) * mismatch
        i = int(dist.argmin())
        self.far += dist[i] > 0.01
        self.asked += 1
        return self.answers[i]


def run(driver, replay, space, seed, budget, overrides, starts):
    proc = subprocess.Popen([driver], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            text=True, bufsize=1)
    setup = {"space": bo.ga_space(space), "preset": "guided", "seed": seed,
             "designs": bo.seeded_designs(space, starts),
             "overrides": dict(overrides, max_iterations=budget)}
    proc.stdin.write(json.dumps(setup) + "\n")
    scores = []
    while True:
        msg = json.loads(proc.stdout.readline())
        if "done" in msg:
            break
        tell = []
        for a in msg["ask"]:
            score, sha = replay(a["values"])
            scores.append(score)
            tell.append({"index": a["index"], "score": score, "mesh_sha256": sha})
        proc.stdin.write(json.dumps({"tell": tell}) + "\n")
    proc.stdin.close()
    proc.wait()
    return bo.curve_of(scores)


def tpe_medians(run_cache, part):
    """TPE's median best at 90 and at 400 from bench_optimizers' finished runs."""
    curves = {}
    path = os.path.join(run_cache, part + ".jsonl")
    if os.path.exists(path):
        with open(path) as f:
            for line in f:
                try:
                    key, r = json.loads(line)
                except ValueError:
                    continue
                k = json.loads(key)
                if k[0] == "tpe" and len(r["curve"]) >= len(curves.get(k[1], [])):
                    curves[k[1]] = r["curve"]

    def med(n):
        c = [v[n - 1] for v in curves.values() if len(v) >= n]
        return statistics.median(c) if c else math.nan
    return med(90), med(400)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cache", required=True, help="bench_optimizers' --cache file")
    ap.add_argument("--run-cache", default=os.path.join(bo.BUILD, "bench_optimizers_runs"))
    ap.add_argument("--parts", default=",".join(bo.PARTS))
    ap.add_argument("--seeds", type=int, default=100)
    ap.add_argument("--first-seed", type=int, default=1)
    ap.add_argument("--budget", type=int, default=90)
    ap.add_argument("--overrides", default="{}")
    ap.add_argument("--starts", default="adapter",
                    help="as bench_optimizers.py's: 'adapter', 'none' or a JSON file (a list, "
                    "or lists by part)")
    args = ap.parse_args()

    bo.ensure_driver()
    ev = bo.Evaluator(1, 5000, {})
    describe = ev.describe()
    ev.close()
    space = bo.recommended_space(describe)
    starts = describe.get("starts", []) if args.starts == "adapter" else []
    if args.starts not in ("adapter", "none"):
        with open(args.starts) as f:
            starts = json.load(f)
    rows = {}
    with open(args.cache) as f:
        for line in f:
            try:
                metric, path, params, score, sha, _ = json.loads(line)
            except ValueError:
                continue  # a line cut by an interrupted bench
            part = os.path.basename(path)[:-4]
            # bench_optimizers' default metric: size S, max_edge 1.5 S
            if metric != json.dumps({"size": bo.PARTS.get(part, 0.1),
                                     "max_edge": {"relative": 1.5}}, sort_keys=True):
                continue
            rows.setdefault(part, []).append((params, score, sha))
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    overrides = json.loads(args.overrides)
    total = {"r50": [], "r90": [], "spread": [], "far": []}
    for part in args.parts.split(","):
        if part not in rows:
            print(f"{part}: no cached evaluations", file=sys.stderr)
            continue
        replay = Replay(space, rows[part])
        with ThreadPoolExecutor(2) as ex:
            mine = starts.get(part, []) if isinstance(starts, dict) else starts
            curves = list(ex.map(lambda s: run(bo.GA_DRIVER, replay, space, s, args.budget,
                                               overrides, mine), seeds))
        t90, t400 = tpe_medians(args.run_cache, part)
        m50 = statistics.median(bo.at(c, 50) for c in curves)
        m90 = statistics.median(bo.at(c, 90) for c in curves)
        groups = [curves[i:i + 5] for i in range(0, len(curves) - 4, 5)]
        spread = statistics.mean(bo.spread([bo.at(c, 50) for c in g]) for g in groups)
        r50, r90 = m50 / t90, m90 / t400
        far = replay.far / max(replay.asked, 1)
        print(f"{part:<10} @50/TPE@90 {r50:.3f}  @90/TPE@400 {r90:.3f}  spread@50 {spread:.2f}"
              f"  far {far:.0%}")
        total["r50"].append(r50)
        total["spread"].append(spread)
        total["far"].append(far)
        if not math.isnan(r90):
            total["r90"].append(r90)
    print("mean       " + "  ".join(f"{k} {statistics.mean(v):.4f}" for k, v in total.items()
                                    if v))


if __name__ == "__main__":
    main()
