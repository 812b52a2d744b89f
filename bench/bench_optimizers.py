#!/usr/bin/python3
"""bench/bench_optimizers.py: meshtune's default optimizer against Optuna's TPE sampler and
random search, on hard 2D parts (bench/parts/*.geo), over exactly the Gmsh adapter's
recommended space, scored by the same worker with the same metric.

Every method meshes through build/meshtune-worker-gmsh over its JSON-lines protocol
(adapters/PROTOCOL.md). meshtune's GA runs in build/bench/ga_driver (ga/ as the scheduler
drives it: the mesher's defaults seeded, a generation asked, its new candidates meshed, the
results told with their mesh hashes). Optuna's samplers get the same space as Optuna
distributions. Evaluations are cached by (part, parameters) across methods, because the
mesher is deterministic for a given request; the time of a cached evaluation is the time it
took when it was meshed, so "time to budget" is optimizer time plus meshing time, as if run
alone.

Prints per part the median best score per method and budget with the wall time to the
method's budget (optimizer plus meshing, and per mesh), the ratio of meshtune's median best at
50 to TPE's at 90 (target <= 1.0), meshtune at 90 against TPE at 400 (target < 1), the spread
over seeds, (max - min) / median of the best at 50, of the paper's fast preset and of
meshtune's default job (target <= 0.2), then a verdict per target. Not a test: it prints
numbers.

Finished runs are kept in --run-cache (build/bench_optimizers_runs/PART.jsonl) by part text,
seed, space, metric and timeout, meshtune's and the fast preset's also by the GA driver's
binary and settings: a rerun takes them from there, so after a change to ga/ only meshtune's
runs are meshed again (and TPE at 400 is run once per part and seed).

Usage: bench/bench_optimizers.py [--parts a,b] [--seeds 5] [--budgets 50,90,400]
       [--methods meshtune,fast,tpe,random] [--long tpe] [--workers N] [--max-edge 1.5]
       [--metric JSON] [--json OUT] [--overrides JSON] [--tpe-seeds N] [--one-run]
       [--starts adapter|none|FILE] [--best-meshes DIR]
--starts gives meshtune's start designs (ga/README.md, "Start designs"): the worker's, as a
guided job seeds them (the default), none, or a JSON file, a list or lists by part (how the
leave-one-out figures were measured: each part's designs chosen without it).
--tpe-seeds N compares meshtune's --seeds with the Optuna runs of seeds 1 .. N kept in
--run-cache (none is run). meshtune runs once per budget, each budget's best from the run
of that budget, because the guided preset's endgame (its last third) depends on the budget;
--one-run cuts every budget from one run instead, for settings without an endgame. The parts fork and tee were drawn for validation
only (ga/README.md); clevis, gear and rib after the start designs were chosen, which they
were not chosen from.
Only the --long methods run to the largest budget, the others to the next one (the targets
compare meshtune at 90 with TPE at 400). Optuna comes from Debian's python3-optuna, hence
/usr/bin/python3.
"""
import argparse
import hashlib
import json
import math
import os
import statistics
import subprocess
import sys
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
BUILD = os.environ.get("BUILD", os.path.join(ROOT, "build"))
GA_DRIVER = os.environ.get("BENCH_GA_DRIVER", os.path.join(BUILD, "bench", "ga_driver"))

# S per part: every part is drawn around 0.1 (bench/parts/*.geo say what is hard in each).
PARTS = {
    "lbracket": 0.1,
    "slot": 0.1,
    "channel": 0.1,
    "holes": 0.1,
    "sector": 0.1,
    "airfoil": 0.1,
    "fork": 0.1,
    "tee": 0.1,
    "clevis": 0.1,
    "gear": 0.1,
    "rib": 0.1,
}


class Worker:
    """One meshtune-worker-gmsh process; one request at a time."""

    def __init__(self, timeout_ms):
        self.proc = subprocess.Popen(
            [os.path.join(BUILD, "meshtune-worker-gmsh"), "--timeout-ms", str(timeout_ms)],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
            text=True, bufsize=1)
        self.next_id = 0

    def request(self, req):
        self.next_id += 1
        req = dict(req, id=self.next_id)
        self.proc.stdin.write(json.dumps(req) + "\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError("the worker exited")
        return json.loads(line)

    def close(self):
        self.proc.stdin.close()
        self.proc.wait()


class Evaluator:
    """Meshes parameter sets on a few workers in parallel, with a cache shared by methods."""

    def __init__(self, nworkers, timeout_ms, metric, cache_file=None):
        self.workers = [Worker(timeout_ms) for _ in range(nworkers)]
        self.metric = metric
        self.cache = {}
        self.lock = threading.Lock()
        self.metric_key = json.dumps(metric, sort_keys=True)
        self.cache_out = None
        if cache_file:
            # Lines of [metric, path, params, score, sha, seconds] from earlier runs with the
            # same worker: what they meshed is not meshed again.
            if os.path.exists(cache_file):
                with open(cache_file) as f:
                    for line in f:
                        m, path, params, score, sha, took = json.loads(line)
                        if m == self.metric_key:
                            self.cache[(path, params)] = (score, sha, took)
            self.cache_out = open(cache_file, "a")

    def describe(self):
        return self.workers[0].request({"op": "describe"})

    def _one(self, worker, path, params):
        key = (path, json.dumps(params, sort_keys=True))
        with self.lock:
            if key in self.cache:
                return self.cache[key]
        t0 = time.monotonic()
        ans = worker.request({"op": "mesh", "geometry": {"path": path}, "params": params,
                              "metric": self.metric})
        took = time.monotonic() - t0
        if ans.get("status") == "ok":
            # A worker without "mesh_sha256" (older than the mesh-identity interface): the
            # raw statistics stand in for it; different meshes practically never share all
            # their means to the last bit, identical ones always do.
            sha = ans.get("mesh_sha256") or hashlib.sha256(
                json.dumps(ans["stats"], sort_keys=True).encode()).hexdigest()
            res = (ans["score"]["total"], sha, took)
        else:
            if ans.get("cause") == "geometry":
                raise RuntimeError(f"{path}: {ans.get('reason')}")
            res = (None, None, took)
        with self.lock:
            self.cache[key] = res
            if self.cache_out:
                self.cache_out.write(json.dumps([self.metric_key, path, key[1], *res]) + "\n")
                self.cache_out.flush()
        return res

    def evaluate(self, path, param_sets):
        """[(score or None, mesh_sha256, seconds)] in the order given."""
        out = [None] * len(param_sets)
        todo = list(range(len(param_sets)))

        def run(worker):
            while True:
                with self.lock:
                    if not todo:
                        return
                    i = todo.pop(0)
                out[i] = self._one(worker, path, param_sets[i])

        threads = [threading.Thread(target=run, args=(w,)) for w in self.workers]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        return out

    def close(self):
        for w in self.workers:
            w.close()
        if self.cache_out:
            self.cache_out.close()


def recommended_space(describe):
    """The adapter's recommended variables, typed as the daemon types them (proto/jobspec.c):
    a list of dicts with name, type, min/max or values, relative, default."""
    params = {p["name"]: p for p in describe["parameters"]}
    space = []
    for rec in describe["recommended"]:
        p = params[rec["name"]]
        v = {"name": rec["name"], "type": p["type"], "default": p.get("default"),
             "relative": bool(rec.get("relative", p.get("relative", False)))}
        if p["type"] in ("real", "int"):
            v["min"] = rec.get("min", p.get("min"))
            v["max"] = rec.get("max", p.get("max"))
        elif p["type"] == "categorical":
            v["values"] = rec.get("values", p.get("values"))
        space.append(v)
    return space


def ga_space(space):
    out = []
    for v in space:
        g = {"name": v["name"], "type": v["type"]}
        if v["type"] in ("real", "int"):
            g["min"], g["max"] = v["min"], v["max"]
        elif v["type"] == "categorical":
            g["values"] = len(v["values"])
        out.append(g)
    return out


def default_design(space):
    """jobspec_default_values: the mesher's defaults, a relative size at 1, clamped."""
    x = []
    for v in space:
        d = v["default"]
        if v["type"] == "categorical":
            x.append(float(v["values"].index(d)))
        elif v["type"] == "bool":
            x.append(1.0 if d else 0.0)
        else:
            d = 1.0 if v["relative"] else float(d)
            x.append(min(max(d, v["min"]), v["max"]))
    return x


def to_params(space, x):
    """jobspec_params: decoded GA values to a worker request's params."""
    params = {}
    for v, val in zip(space, x):
        if v["type"] == "categorical":
            params[v["name"]] = v["values"][int(val)]
        elif v["type"] == "int":
            params[v["name"]] = int(round(val))
        elif v["type"] == "bool":
            params[v["name"]] = int(val != 0)
        elif v["relative"]:
            params[v["name"]] = {"relative": val}
        else:
            params[v["name"]] = val
    return params


def curve_of(scores):
    best, out = math.inf, []
    for s in scores:
        if s is not None and s < best:
            best = s
        out.append(best)
    return out


def ensure_driver():
    """Builds the GA driver through make unless BENCH_GA_DRIVER names one: always, because a
    driver older than ga/ would measure an optimizer that is gone."""
    if "BENCH_GA_DRIVER" not in os.environ:
        subprocess.run(["make", "-s", "-C", ROOT, f"BUILD={BUILD}", GA_DRIVER], check=True)


def start_values(space, params):
    """A start design (parameters as job.submit takes them) as GA values, as the daemon seeds
    it (jobspec_values_from_params, clamped): a variable the start does not set at its
    default, a value outside its range clamped into it, an unknown categorical value at the
    default."""
    x = default_design(space)
    for i, v in enumerate(space):
        if v["name"] not in params:
            continue
        p = params[v["name"]]
        if v["type"] == "categorical":
            if p in v["values"]:
                x[i] = float(v["values"].index(p))
        elif v["type"] == "bool":
            x[i] = 1.0 if p else 0.0
        else:
            p = float(p["relative"]) if isinstance(p, dict) else float(p)
            x[i] = min(max(p, v["min"]), v["max"])
    return x


def seeded_designs(space, starts):
    """Generation 1's seeded designs as a job seeds them: the defaults, then each start not
    equal to one already seeded."""
    designs = [default_design(space)]
    for params in starts or []:
        x = start_values(space, params)
        if x not in designs:
            designs.append(x)
    return designs


def run_ga(ev, path, space, preset, seed, budget, overrides=None, starts=None):
    """meshtune's optimizer; returns (best-so-far per mesh, optimizer seconds, mesh seconds,
    the best design's GA values or None)."""
    drv = subprocess.Popen([GA_DRIVER], stdin=subprocess.PIPE,
                           stdout=subprocess.PIPE, text=True, bufsize=1)
    setup = {"space": ga_space(space), "preset": preset, "seed": seed,
             "designs": seeded_designs(space, starts)}
    setup["overrides"] = dict(overrides or {})
    if budget is not None:
        setup["overrides"]["max_iterations"] = budget
    drv.stdin.write(json.dumps(setup) + "\n")
    scores, mesh_s, t0 = [], 0.0, time.monotonic()
    while True:
        msg = json.loads(drv.stdout.readline())
        if "done" in msg:
            break
        ask = msg["ask"]
        res = ev.evaluate(path, [to_params(space, a["values"]) for a in ask])
        tell = []
        for a, (score, sha, took) in zip(ask, res):
            scores.append(score)
            mesh_s += took
            tell.append({"index": a["index"], "score": score, "mesh_sha256": sha})
        drv.stdin.write(json.dumps({"tell": tell}) + "\n")
    drv.stdin.close()
    drv.wait()
    total = time.monotonic() - t0
    return curve_of(scores), max(total - mesh_s, 0.0), mesh_s, msg.get("best")


def optuna_distributions(space):
    import optuna  # run_optuna has checked it is there
    d = {}
    for v in space:
        if v["type"] == "real":
            d[v["name"]] = optuna.distributions.FloatDistribution(v["min"], v["max"])
        elif v["type"] == "int":
            d[v["name"]] = optuna.distributions.IntDistribution(int(v["min"]), int(v["max"]))
        elif v["type"] == "categorical":
            d[v["name"]] = optuna.distributions.CategoricalDistribution(v["values"])
        else:
            d[v["name"]] = optuna.distributions.CategoricalDistribution([False, True])
    return d


def run_optuna(ev, path, space, sampler_name, seed, budget):
    """Optuna 3.1's TPE (defaults) or random sampler, one trial at a time (TPE's best case).
    A failed mesh is a failed trial, as an Optuna user would report it. Returns what run_ga
    does, the best trial's values in the GA's form."""
    try:
        import optuna
    except ImportError:
        sys.exit("bench_optimizers: no optuna module for this Python; run it with Debian's "
                 "/usr/bin/python3 (package python3-optuna, scripts/deps)")
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    sampler = (optuna.samplers.TPESampler(seed=seed) if sampler_name == "tpe"
               else optuna.samplers.RandomSampler(seed=seed))
    study = optuna.create_study(sampler=sampler, direction="minimize")
    dists = optuna_distributions(space)
    scores, mesh_s, t0 = [], 0.0, time.monotonic()
    for _ in range(budget):
        trial = study.ask(dists)
        x = []
        for v in space:
            val = trial.params[v["name"]]
            if v["type"] == "categorical":
                x.append(v["values"].index(val))
            elif v["type"] == "bool":
                x.append(1 if val else 0)
            else:
                x.append(val)
        score, _, took = ev.evaluate(path, [to_params(space, x)])[0]
        mesh_s += took
        scores.append(score)
        if score is None:
            study.tell(trial, state=optuna.trial.TrialState.FAIL)
        else:
            study.tell(trial, score)
    total = time.monotonic() - t0
    best = None
    if any(t.state == optuna.trial.TrialState.COMPLETE for t in study.trials):
        p = study.best_trial.params
        best = [
            float(v["values"].index(p[v["name"]])) if v["type"] == "categorical" else
            (1.0 if p[v["name"]] else 0.0) if v["type"] == "bool" else float(p[v["name"]])
            for v in space]
    return curve_of(scores), max(total - mesh_s, 0.0), mesh_s, best


def write_best_meshes(ev, path, part, space, results, methods, budget, args, starts, out):
    """For meshtune and TPE, the best mesh after `budget` meshes of the seed whose best is the
    median (the lower middle one for an even count), run again on the evaluation cache and
    meshed into OUT/PART-METHOD.msh; prints the scores."""
    os.makedirs(out, exist_ok=True)
    for m in ("meshtune", "tpe"):
        if m not in methods or not results.get(m):
            continue
        finals = sorted((at(r["curve"], budget), seed + 1) for seed, r in enumerate(results[m]))
        score, seed = finals[(len(finals) - 1) // 2]
        if m == "meshtune":
            best = run_ga(ev, path, space, args.preset, seed, budget,
                          json.loads(args.overrides), starts)[3]
        else:
            best = run_optuna(ev, path, space, "tpe", seed, budget)[3]
        if best is None:
            continue
        dest = os.path.join(out, f"{part}-{m}.msh")
        ans = ev.workers[0].request({"op": "mesh", "geometry": {"path": path},
                                     "params": to_params(space, best), "metric": ev.metric,
                                     "output": {"path": os.path.abspath(dest)}})
        got = ans.get("score", {}).get("total")
        print(f"{part} {m}: seed {seed}, median best at {budget} {score:.4f}, mesh {dest} "
              f"(scored {got if got is None else round(got, 4)})")


class RunCache:
    """Finished runs of one part, one JSON line each: [key, run]. Optuna's samplers do not
    know the budget, so the first n trials of a longer run are the run of budget n and the
    longest run of a key serves every budget up to its length. meshtune's runs are keyed by
    the driver binary and settings too (run_key), and their budget is part of the settings.
    One file per part, so benches of different parts may run at the same time."""

    def __init__(self, directory, part):
        self.runs, self.path = {}, None
        if not directory:
            return
        os.makedirs(directory, exist_ok=True)
        self.path = os.path.join(directory, part + ".jsonl")
        if os.path.exists(self.path):
            with open(self.path) as f:
                for line in f:
                    try:
                        key, run = json.loads(line)
                    except ValueError:
                        continue  # a line cut by an interrupted bench
                    if len(run["curve"]) >= len(self.runs.get(key, {}).get("curve", [])):
                        self.runs[key] = run

    def get(self, key):
        return self.runs.get(key)

    def put(self, key, run):
        if not self.path:
            return
        self.runs[key] = run
        with open(self.path, "a") as f:
            f.write(json.dumps([key, run]) + "\n")


def file_sha256(path):
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def run_key(method, seed, space, metric, timeout_ms, path, ga_setup=None):
    """What a run depends on: the part's text, so an edited part is rerun, and for meshtune's
    methods the GA driver's binary and settings, so a changed optimizer is rerun too."""
    key = [method, seed, space, metric, timeout_ms, file_sha256(path)]
    if ga_setup is not None:
        key += [file_sha256(GA_DRIVER), ga_setup]
    return json.dumps(key, sort_keys=True)


def at(curve, n):
    if not curve:
        return math.inf
    return curve[min(n, len(curve)) - 1]


def median_or_nan(values):
    return statistics.median(values) if values else math.nan


def spread(values):
    med = statistics.median(values)
    return (max(values) - min(values)) / med if med else math.inf


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--parts", default=",".join(PARTS))
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--budgets", default="50,90,400")
    ap.add_argument("--methods", default="meshtune,fast,tpe,random")
    ap.add_argument("--long", default="tpe",
                    help="methods that run to the largest budget (the others stop at the next)")
    ap.add_argument("--preset", default="guided", help="meshtune's preset (the jobs' default)")
    ap.add_argument("--overrides", default="{}",
                    help="GA config overrides for meshtune as JSON, e.g. '{\"guided\": 8}'")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--timeout-ms", type=int, default=5000)
    ap.add_argument("--max-edge", type=float, default=1.5,
                    help="oversize limit relative to S (metric.max_edge)")
    ap.add_argument("--metric", help="metric settings as JSON (replaces size/max-edge)")
    ap.add_argument("--json", help="write every curve there")
    ap.add_argument("--cache", help="keep every evaluation in this file and reuse it (the "
                    "wall times stay those of the first meshing)")
    ap.add_argument("--run-cache", default=os.path.join(BUILD, "bench_optimizers_runs"),
                    help="directory of finished Optuna runs (TPE, random) by part, seed, "
                    "space and metric: a rerun takes them from there and reruns only "
                    "meshtune ('' disables)")
    ap.add_argument("--tpe-seeds", type=int,
                    help="take Optuna's samplers' runs of seeds 1 .. N from --run-cache, as "
                    "long as they were kept, and run none (to compare more meshtune seeds, or "
                    "variants, with the TPE runs already kept)")
    ap.add_argument("--one-run", dest="budget_runs", action="store_false",
                    help="cut meshtune's budgets from one run (for settings without the "
                    "endgame); by default each budget's best comes from a run of that budget, "
                    "as a job of that max_iterations would run")
    ap.add_argument("--starts", default="adapter",
                    help="meshtune's start designs: 'adapter' (the worker's, as a job of the "
                    "guided preset gets them), 'none', or a JSON file with a list of parameter "
                    "sets, or an object of such lists by part (e.g. each part's leave-one-out "
                    "portfolio)")
    ap.add_argument("--best-meshes", metavar="DIR",
                    help="also write, per part, the best mesh at the short budget of meshtune's "
                    "and TPE's median seed to DIR/PART-METHOD.msh (for meshtune render)")
    ap.add_argument("--reuse", help="take the runs of a part and method found in this --json "
                    "file of an earlier run (same seeds and settings) instead of running them")
    args = ap.parse_args()

    budgets = sorted(int(b) for b in args.budgets.split(","))
    methods = args.methods.split(",")
    for m in methods:
        if m not in ("meshtune", "fast", "tpe", "random"):
            sys.exit(f"bench_optimizers: unknown method {m!r} (meshtune, fast, tpe, random)")
    parts = args.parts.split(",")
    for p in parts:
        if not os.path.exists(os.path.join(HERE, "parts", p + ".geo")):
            sys.exit(f"bench_optimizers: no part {p!r} in bench/parts")
    ensure_driver()

    reuse = {}
    if args.reuse:
        with open(args.reuse) as f:
            reuse = json.load(f)
    top = budgets[-1]
    long_methods = args.long.split(",")
    short = budgets[-2] if len(budgets) > 1 else top
    results = {}
    for part in parts:
        size = PARTS.get(part, 0.1)
        metric = (json.loads(args.metric) if args.metric
                  else {"size": size, "max_edge": {"relative": args.max_edge}})
        ev = Evaluator(args.workers, args.timeout_ms, metric, args.cache)
        runs_cache = RunCache(args.run_cache, part)
        space = recommended_space(ev.describe())
        path = os.path.join(HERE, "parts", part + ".geo")
        default = ev.evaluate(path, [to_params(space, default_design(space))])[0][0]
        starts = []
        if args.preset == "guided" and args.starts == "adapter":
            starts = ev.describe().get("starts", [])
        elif args.starts not in ("adapter", "none"):
            with open(args.starts) as f:
                starts = json.load(f)
            if isinstance(starts, dict):
                starts = starts.get(part, [])
        results[part] = {"default": default}
        for m in methods:
            if m in reuse.get(part, {}) and len(reuse[part][m]) >= args.seeds:
                # seeds 1 .. --seeds of an earlier run with the same settings
                results[part][m] = reuse[part][m][:args.seeds]
                print(f"  {part} {m}: {args.seeds} runs from {args.reuse}", file=sys.stderr)
                continue
            runs = []
            budget = top if m in long_methods else short
            nseeds = args.tpe_seeds if m in ("tpe", "random") and args.tpe_seeds else args.seeds
            if m == "meshtune" and args.budget_runs:
                for b in budgets:
                    if b < short:
                        results[part][f"meshtune@{b}"] = [
                            run_ga(ev, path, space, args.preset, seed, b,
                                   json.loads(args.overrides), starts)
                            for seed in range(1, args.seeds + 1)]
                        results[part][f"meshtune@{b}"] = [
                            {"curve": r[0], "optimizer_s": r[1], "mesh_s": r[2]}
                            for r in results[part][f"meshtune@{b}"]]
            for seed in range(1, nseeds + 1):
                ga_setup = None
                if m == "meshtune":
                    ga_setup = [args.preset, json.loads(args.overrides), budget]
                    if starts:
                        ga_setup.append(starts)
                elif m == "fast":
                    ga_setup = ["fast"]
                key = run_key(m, seed, space, metric, args.timeout_ms, path, ga_setup)
                cached = runs_cache.get(key)
                if m in ("tpe", "random") and args.tpe_seeds:
                    if cached:
                        runs.append(dict(cached, curve=cached["curve"][:budget]))
                    continue
                if cached and (len(cached["curve"]) >= budget or m == "fast"):
                    # a longer run cut to this budget: its times scaled to the part kept
                    # (approximately: TPE's cost per trial grows with the trials)
                    keep = min(1.0, budget / max(len(cached["curve"]), 1))
                    runs.append(dict(cached, curve=cached["curve"][:budget],
                                     optimizer_s=cached["optimizer_s"] * keep,
                                     mesh_s=cached["mesh_s"] * keep))
                    results[part][m] = runs
                    continue
                if m == "meshtune":
                    r = run_ga(ev, path, space, args.preset, seed, budget,
                               json.loads(args.overrides), starts)
                elif m == "fast":
                    r = run_ga(ev, path, space, "fast", seed, None)  # as shipped: 50 at most
                else:
                    r = run_optuna(ev, path, space, m, seed, budget)
                runs.append({"curve": r[0], "optimizer_s": r[1], "mesh_s": r[2]})
                runs_cache.put(key, runs[-1])
                results[part][m] = runs
                if args.json:  # after every run, so an interrupted bench keeps what it did
                    with open(args.json, "w") as f:
                        json.dump(results, f)
                print(f"  {part} {m} seed {seed}: best {r[0][-1]:.4f} after {len(r[0])} "
                      f"meshes ({r[1]:.1f} s optimizer, {r[2]:.1f} s meshing)",
                      file=sys.stderr, flush=True)
            results[part][m] = runs
        if args.best_meshes:
            write_best_meshes(ev, path, part, space, results[part], methods, short, args,
                              starts, args.best_meshes)
        ev.close()

    print(f"median best over {args.seeds} seeds (lower is better); metric: "
          f"{args.metric or f'size S, max_edge {args.max_edge} S'}")
    header = f"{'part':<10} {'method':<9}" + "".join(f" {'@' + str(b):>9}" for b in budgets)
    print(header + f" {'s/run':>7} {'s/mesh':>7}")
    rows = []
    for part in parts:
        r = results[part]
        med = {}
        for m in methods:
            # with --tpe-seeds, the kept runs long enough for the budget
            med[m] = {b: median_or_nan([at(x["curve"], b) for x in r.get(f"{m}@{b}", r[m])
                                        if len(x["curve"]) >= b or not args.tpe_seeds])
                      if all(len(x["curve"]) >= b or m == "fast" for x in r[m]) or
                      (args.tpe_seeds and any(len(x["curve"]) >= b for x in r[m]))
                      else math.nan
                      for b in budgets}
            # wall time to the method's budget: optimizer plus meshing, as if run alone
            secs = median_or_nan([x["optimizer_s"] + x["mesh_s"] for x in r[m]])
            per = median_or_nan([(x["optimizer_s"] + x["mesh_s"]) / max(len(x["curve"]), 1)
                                 for x in r[m]])
            print(f"{part:<10} {m:<9}" + "".join(f" {med[m][b]:9.4f}" for b in budgets) +
                  f" {secs:7.1f} {per:7.3f}")
        row = {"part": part, "default": r["default"]}
        if "meshtune" in med and "tpe" in med:
            if 50 in budgets and 90 in budgets:
                row["r50"] = med["meshtune"][50] / med["tpe"][90]
            if 90 in budgets and 400 in budgets:
                row["r90"] = med["meshtune"][90] / med["tpe"][400]
        if "fast" in r and 50 in budgets:
            row["fast_spread"] = spread([at(x["curve"], 50) for x in r["fast"]])
        if "meshtune" in r and 50 in budgets:
            row["spread50"] = spread([at(x["curve"], 50)
                                      for x in r.get("meshtune@50", r["meshtune"])])
        for m in ("meshtune", "tpe"):
            if m in r:
                row[m + "_s"] = median_or_nan([x["optimizer_s"] + x["mesh_s"] for x in r[m]])
        rows.append(row)

    def cell(row, k, fmt="{:.3f}"):
        return fmt.format(row[k]) if k in row and not math.isnan(row[k]) else "-"

    print()
    print(f"{'part':<10} {'default':>8} {'mt@50/TPE@90':>13} {'mt@90/TPE@400':>14} "
          f"{'fast spread':>12} {'mt spread@50':>13} {'mt s':>6} {'TPE s':>6}")
    for row in rows:
        print(f"{row['part']:<10} {row['default']:8.3f} {cell(row, 'r50'):>13} "
              f"{cell(row, 'r90'):>14} {cell(row, 'fast_spread'):>12} "
              f"{cell(row, 'spread50'):>13} {cell(row, 'meshtune_s', '{:.0f}'):>6} "
              f"{cell(row, 'tpe_s', '{:.0f}'):>6}")
    print()
    verdicts = []
    r50 = [row["r50"] for row in rows if "r50" in row]
    if r50:
        ok = sum(x <= 1.0 for x in r50)
        verdicts.append(f"target 1, meshtune@50 / TPE@90 <= 1.0 on every part: "
                        f"{'MET' if ok == len(r50) else 'MISSED'} ({ok} of {len(r50)} parts)")
    r90 = [row["r90"] for row in rows if "r90" in row]
    if r90:
        ok = sum(x < 1.0 for x in r90)
        verdicts.append(f"target 2, meshtune@90 beats TPE@400 on most parts: "
                        f"{'MET' if 2 * ok > len(r90) else 'MISSED'} ({ok} of {len(r90)} parts)")
    for k, name in (("fast_spread", "the paper's fast preset"),
                    ("spread50", "meshtune's default job cut at 50")):
        sp = [row[k] for row in rows if k in row]
        if sp:
            ok = sum(x <= 0.2 for x in sp)
            verdicts.append(f"target 3, spread of {name} <= 0.2: "
                            f"{'MET' if ok == len(sp) else 'MISSED'} ({ok} of {len(sp)} parts, "
                            f"{min(sp):.2f}-{max(sp):.2f})")
    for v in verdicts:
        print(v)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f)


if __name__ == "__main__":
    main()
