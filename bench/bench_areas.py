#!/usr/bin/env python3
"""bench/bench_areas.py: area jobs on the bundled fan blade skin (data/fanblade.geo, 26 areas).

(a) Per-area parameters against one global set. The area job tunes every area on its own with
BUDGET meshes per area under the default divisions ("matched", proto/PROTOCOL.md "Area jobs":
opposite sides of four-sided areas take one count per class, chosen in phase 1 by a model of
the metric on structured grids, "counts": "grid"; matched four-sided areas meshed as
structured grids, "mapped"); the global job tunes one parameter set for the whole model as an
ordinary job with the same total budget in meshes (26 x BUDGET meshes of the whole model, each
of which meshes every area). The global set is then meshed on every area three ways, all
conforming, all scored under the same metric: under the per-curve rule of "divisions":
"areas" (every curve by its own length at the set's size, Gmsh's free mesher on every area:
the model one global set really makes, the comparison the target is about), under the classes
rule (every class divided by the set's own size) and on the very counts the area job's
assembled mesh has, these two as an area job with that set everywhere meshes them (structured
grids where the sides match). A tie counts as not better. Also printed: a two-stage run in the
same total budget (a global job of half of it, then the area job warm-started from its best
with the other half), once with the default divisions and once with the classes at the size
the global stage meshes at, a global set of the area job's own meshing work (BUDGET meshes of
the whole model), each other divisions mode, the default without structured grids
("mapped": false) and with the plan's ceil(L / S) counts ("counts": "ceil"), and the share of
four-curve areas whose opposite curves match. The target is better on at least 80 % of the
areas and in total. What the counts could reach: every class's count swept over the range the
plan chooses from, structured grids throughout, each area with its own best parameters (the
share better than the per-curve global set at the count of each class that wins most of its
areas), and what splitting a row's class would cost (each area free-meshed with one side two
edges off its opposite, the best of a few parameter sets, and the same strips as the
structured transition "transitions" meshes them with: how many stay better than that global
set), and the default with "transitions": true (how many strips the plan gives a transition,
and its share and total against the per-curve global set).

(b) The area job's wall time with 1 and with 2 local workers, and with 2 workers as Slurm job
steps (srun) on the single-node cluster scripts/slurm-local starts (root only; the row says
why when it cannot run).

Not run by `make bench` (it takes minutes): `python3 bench/bench_areas.py` (BUILD=build by
default; BENCH_AREAS_BUDGET sets the meshes per area, default 20; BENCH_AREAS_WALL_ONLY=1
runs (b) alone, BENCH_AREAS_COMPARE_ONLY=1 (a) alone).
"""
import json
import os
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "tests", "integration"))
import area_test as at  # noqa: E402
import daemon_test as dt  # noqa: E402
from collections import Counter  # noqa: E402

BLADE = os.path.join(ROOT, "data", "fanblade.geo")
WORKER = os.path.join(ROOT, dt.BUILD, "meshtune-worker-gmsh")
BUDGET = int(os.environ.get("BENCH_AREAS_BUDGET", "20"))
WALL_ONLY = os.environ.get("BENCH_AREAS_WALL_ONLY") == "1"  # (b) alone: a minute
COMPARE_ONLY = os.environ.get("BENCH_AREAS_COMPARE_ONLY") == "1"  # (a) alone
METRIC = {"size": 0.3, "max_edge": 0.3}
# MeshAdapt (1) takes tens of seconds on the thin areas with fixed boundaries, and the
# full-quad recombinations (2, 3) abort in Gmsh 4.8.4 on most of them: both jobs keep to the
# rest, so neither spends its budget on them.
VARIABLES = [{"name": "Mesh.Algorithm", "values": [5, 6, 9]},
             {"name": "Mesh.RecombineAll"},
             {"name": "Mesh.RecombinationAlgorithm", "values": [0, 1]},
             {"name": "Mesh.Smoothing", "min": 0, "max": 10},
             {"name": "Mesh.MeshSizeMax", "relative": True, "min": 0.67, "max": 1.5},
             {"name": "Mesh.MeshSizeFactor", "min": 0.5, "max": 2}]


def spec(**over):
    s = {"project": "bench", "geometry": {"format": "geo", "content": open(BLADE).read()},
         "metric": METRIC, "variables": VARIABLES, "seed": 3,
         "ga": {"preset": "guided", "overrides": {"max_iterations": BUDGET}}}
    s.update(over)
    return s


def run(d, s, timeout=3600):
    """Submits `s` and waits for it: (job, wall time, client). A job that failed for reasons
    outside its parameters (a loaded machine: an evaluation that timed out without the CPU) is
    submitted again, up to twice: the store keeps what it had evaluated."""
    c = d.client()
    t0 = time.time()
    for attempt in range(3):
        job = c.result("job.submit", s)["job"]
        _, done = c.wait_done(job, timeout=timeout)
        if done["state"] == "done" or done.get("stop_reason") != "environment":
            break
        print("job %d failed (%s): submitted again" % (job, done.get("error")), flush=True)
    assert done["state"] == "done", done
    return job, time.time() - t0, c


def area_scores_of(params, plan, rule, classes=(), counts=None, mapped=True):
    return area_scores_each([params] * len(plan), plan, rule, classes, counts, mapped)


def area_scores_each(params, plan, rule, classes=(), counts=None, mapped=True):
    """Each area of `plan` (spec.areas.list) meshed with `params` by the worker: its score.
    `rule`: "classes" (every curve divided by the set's own size, one count per class of
    `classes`, spec.areas.classes: the conforming model the set makes under the classes rule),
    "curves" (every curve by its own length, the rule of "divisions": "areas"), or "fixed"
    (the counts as listed, or as `counts`, {curve tag: nodes}, gives them). With `mapped` an
    area whose plan entry has sides ("mapped") and whose opposite sides match is meshed as a
    structured grid, as an area job meshes it; without, the free mesher meshes every area, as
    Gmsh meshes the whole model under one parameter set. area_scores_each: area i meshed
    with params[i]."""
    reqs = []
    for i, a in enumerate(plan):
        tags = [t for t, _ in a["curves"]]
        area = {"surface": a["surface"],
                "curves": [[t, counts[t]] for t in tags] if counts else a["curves"]}
        if mapped and a.get("mapped"):
            area["mapped"] = a["mapped"]
            if a.get("transition"):
                area["transition"] = True
        if rule != "fixed":
            area.update(free=tags, size=METRIC["size"], even=True)
        if rule == "classes":
            area["classes"] = [{"curves": c["curves"], "step": c["step"]} for c in classes
                               if set(c["curves"]) & set(tags)]
        reqs.append(json.dumps({"op": "mesh", "id": i, "geometry": {"path": BLADE},
                                "params": params[i], "metric": METRIC, "area": area}))
    r = subprocess.run([WORKER], input="\n".join(reqs) + "\n", capture_output=True, text=True,
                       timeout=3600)
    out = {}
    for line in r.stdout.splitlines():
        a = json.loads(line)
        out[a["id"]] = a["score"]["total"] if a.get("status") == "ok" else float("inf")
    return [out.get(i, float("inf")) for i in range(len(plan))]


def set_size(params):
    """The size a parameter set meshes at under the areas' rule (adapters/PROTOCOL.md, "mesh"'s
    area): max(MeshSizeMax, MeshSizeMin) times MeshSizeFactor, S for an unset maximum."""
    hi = params.get("Mesh.MeshSizeMax", 1e22)
    h = max(hi if 0 < hi < 1e21 else METRIC["size"], params.get("Mesh.MeshSizeMin", 0))
    return h * (params.get("Mesh.MeshSizeFactor") or 1)


def assembled_counts(msh):
    """{curve tag: nodes} of an assembled model (its line elements on each curve, + 1)."""
    _, elems, _, _ = at.parse_msh41(msh)
    lines = Counter(etag for _, edim, etag, _ in elems if edim == 1)
    return {t: n + 1 for t, n in lines.items()}


def matched_share(msh, topology):
    """The share of the model's four-curve areas whose opposite curves carry equal counts in
    the assembled mesh `msh`."""
    n = assembled_counts(msh)
    four = [b for _, b in topology["surfaces"] if len(b) == 4]
    ok = sum(1 for b in four if n[abs(b[0])] == n[abs(b[2])] and n[abs(b[1])] == n[abs(b[3])])
    return ok / len(four)


def count_ceiling(rows, plan, classes, counts, lengths, glob):
    """How many areas one count per class can make better than `glob` (the global set's
    per-area scores), structured grids throughout: every class's count swept over the range
    the plan chooses from (ceil(L / S) to twice it, L its longest curve), the other classes
    at the area job's `counts`, the areas it bounds meshed mapped with their own best
    parameters (rows: the area job's table). Per class the count that wins the most of its
    areas (the lowest area-weighted sum among those), then all of those counts at once.
    Returns (wins at the job's counts, wins at the best counts, the area-weighted total there,
    [(class curves, job's count, best count, wins of its areas at each)])."""
    own = [r["params"] for r in rows]
    curves_of = [set(t for t, _ in a["curves"]) for a in plan]
    score = [r["score"] for r in rows]

    def wins(idx, s):
        return sum(1 for i in idx if s[i] < glob[i] - 1e-12)

    best, report = dict(counts), []
    for c in classes:
        idx = [i for i, cs in enumerate(curves_of) if cs & set(c["curves"])]
        now = counts[c["curves"][0]] - 1
        lo = max(1, -(-max(lengths[t] for t in c["curves"]) // METRIC["size"]))
        top = None
        for edges in range(int(lo), 2 * int(lo) + 1):
            trial = dict(counts)
            trial.update({t: edges + 1 for t in c["curves"]})
            sub = area_scores_each([own[i] for i in idx], [plan[i] for i in idx], "fixed",
                                   counts=trial)
            s = list(score)
            for i, v in zip(idx, sub):
                s[i] = v
            key = (wins(idx, s), -sum(rows[i]["area"] * s[i] for i in idx))
            if top is None or key > top[0]:
                top = (key, edges)
        best.update({t: top[1] + 1 for t in c["curves"]})
        report.append((c["curves"], now, top[1], top[0][0]))
    s = area_scores_each(own, plan, "fixed", counts=best)
    total = sum(r["area"] * v for r, v in zip(rows, s)) / sum(r["area"] for r in rows)
    return wins(range(len(plan)), score), wins(range(len(plan)), s), total, report


def two_apart(plan, counts):
    """Each four-sided area of `plan` with side 2 two edges fewer and two more than `counts`
    give it (its opposite side as it is): [(area index, its entry so)]."""
    out = []
    for i, a in enumerate(plan):
        if 2 not in (a.get("mapped") or []):
            continue
        side = a["curves"][a["mapped"].index(2)][0]
        for d in (-2, 2):
            if counts[side] + d < 2:
                continue
            trial = dict(counts)
            trial[side] += d
            out.append((i, dict(a, curves=[[t, trial[t]] for t, _ in a["curves"]])))
    return out


def free_transitions(rows, plan, counts, glob, base):
    """What splitting a row's class would cost: each four-sided area meshed by the free mesher
    with one of its sides two edges off its opposite (so a row of strips could change its count
    there, the boundary still even), the best of a few parameter sets (the 2D algorithms that
    recombine best, smoothing on, the rest of `base`). Returns [(name, its score, the best such
    score, the global set's)]."""
    sets = [dict(base, **{"Mesh.Algorithm": alg, "Mesh.RecombineAll": 1,
                          "Mesh.RecombinationAlgorithm": ra, "Mesh.Smoothing": 10})
            for alg, ra in ((6, 1), (9, 1), (9, 0))]
    who, params, entries = [], [], []
    for i, entry in two_apart(plan, counts):
        for p in sets:
            who.append(i)
            params.append(p)
            entries.append(entry)
    best = {}
    for i, v in zip(who, area_scores_each(params, entries, "fixed", mapped=False)):
        best[i] = min(best.get(i, float("inf")), v)
    return [(rows[i]["name"], rows[i]["score"], best[i], glob[i]) for i in sorted(best)]


def structured_transitions(rows, plan, counts, glob):
    """The same strips as free_transitions (one side two edges off its opposite), meshed as the
    structured transition an area job with "transitions" meshes them with (its 1-to-3
    templates), each under its own best parameters. Returns [(name, its score, the better of
    the two such scores, the global set's)]."""
    who, params, entries = [], [], []
    for i, entry in two_apart(plan, counts):
        who.append(i)
        params.append(rows[i]["params"])
        entries.append(dict(entry, transition=True))
    best = {}
    for i, v in zip(who, area_scores_each(params, entries, "fixed")):
        best[i] = min(best.get(i, float("inf")), v)
    return [(rows[i]["name"], rows[i]["score"], best[i], glob[i]) for i in sorted(best)]


def slurm_start():
    """SLURM_CONF of the local cluster and whether this run started it, or (None, why)."""
    if os.geteuid() != 0:
        return None, "needs root (scripts/slurm-local starts slurmctld and slurmd)"
    r = subprocess.run([os.path.join(ROOT, "scripts", "slurm-local"), "start"],
                       capture_output=True, text=True)
    conf = [l.split("=", 1)[1] for l in r.stdout.splitlines()
            if l.startswith("export SLURM_CONF=")]
    if r.returncode != 0 or not conf:
        return None, "scripts/slurm-local start failed: " + (r.stderr or r.stdout).strip()
    return (conf[0], "already running" not in r.stdout), None


def compare(label, rows, glob):
    better = sum(1 for r, g in zip(rows, glob) if r["score"] < g - 1e-12)
    same = sum(1 for r, g in zip(rows, glob) if abs(r["score"] - g) <= 1e-3)
    area = [r["area"] for r in rows]
    tot_area = sum(a * r["score"] for a, r in zip(area, rows)) / sum(area)
    tot_glob = sum(a * g for a, g in zip(area, glob)) / sum(area)
    print("%-12s %10s %10s   (%s)" % ("area", "per-area", "global", label))
    for r, g in zip(rows, glob):
        print("%-12s %10.4f %10.4f%s" % (r["name"], r["score"], g, "" if r["score"] < g - 1e-12
                                         else "   (global not worse)"))
    return better / len(rows), same / len(rows), tot_area, tot_glob


def walls_report(walls, slurm, why):
    print("RESULT\tareas: wall time of the area job, 1 worker\t%.1f s\t-\tinfo"
          % walls[(1, False)])
    print("RESULT\tareas: wall time of the area job, 2 workers\t%.1f s\t-\tinfo"
          % walls[(2, False)])
    if slurm:
        print("RESULT\tareas: wall time of the area job, 2 workers as Slurm steps\t%.1f s\t-\t"
              "info" % walls[(2, True)])
    else:
        print("RESULT\tareas: wall time of the area job, 2 workers as Slurm steps\t-\t-\t"
              "not run: %s" % why)
    return 0


def report(label, share, same, tot_area, tot_glob):
    print("RESULT\tareas: %s, per-area better than global (share of areas, ties not better)"
          "\t%.2f\t>= 0.80\t%s" % (label, share, "met" if share >= 0.8 else "missed"))
    print("RESULT\tareas: %s, areas within 1e-3 of the global set's score (share)\t%.2f\t-"
          "\tinfo" % (label, same))
    print("RESULT\tareas: %s, area-weighted total, per-area vs global\t%.4f vs %.4f\t"
          "per-area lower\t%s" % (label, tot_area, tot_glob,
                                   "met" if tot_area < tot_glob else "missed"))


def main():
    tmp = tempfile.mkdtemp(prefix="bench-areas-")
    walls = {}
    slurm, why = slurm_start() if not COMPARE_ONLY else (None, "")
    runs = [(2, None)] if COMPARE_ONLY else [(1, None), (2, None)] + (
        [(2, ["srun", "--ntasks=1", "--cpus-per-task=1", "--quiet"])] if slurm else [])
    try:
        for workers, launcher in runs:
            if launcher:
                dt.ENV["SLURM_CONF"] = slurm[0]
            d = dt.Daemon(extra=["--adapters", dt.gmsh_registry(os.path.join(tmp, "r%d%s.json" % (
                workers, "s" if launcher else "")), workers, launcher)]).start()
            try:
                time.sleep(0.5)
                job, wall, c = run(d, spec(areas="each"))
                walls[(workers, bool(launcher))] = wall
                if workers == 2 and not launcher and not WALL_ONLY:
                    g = c.result("job.get", {"job": job})["spec"]["areas"]
                    plan, n = g["list"], len(g["list"])
                    topology = c.result("geometry.check", {"geometry": spec()["geometry"]})[
                        "geometry"]["topology"]
                    jobs = {g["divisions"]: job}
                    for div in ("classes", "matched", "areas", "plan"):
                        if div not in jobs:
                            jobs[div] = run(d, spec(areas={"select": "each",
                                                           "divisions": div}))[0]
                    # the default without its structured grids: the free mesher on every area
                    jobs["free"] = run(d, spec(areas={"select": "each", "mapped": False}))[0]
                    # and with the plan's counts as they were (ceil(L / S) per class)
                    jobs["ceil"] = run(d, spec(areas={"select": "each", "counts": "ceil"}))[0]
                    # and with structured transitions where the plan would split a row
                    jobs["transitions"] = run(d, spec(areas={"select": "each",
                                                             "transitions": True}))[0]
                    areas_of = {}
                    for div, jid in jobs.items():
                        r = c.result("job.result", {"job": jid, "mesh": "msh"})
                        areas_of[div] = (r, c.result("job.get", {"job": jid})["spec"]["areas"])
                    gjob, gwall, _ = run(d, spec(ga={"preset": "guided",
                                                     "overrides": {"max_iterations": n * BUDGET}}))
                    gres = c.result("job.result", {"job": gjob})
                    # a global set of the area job's meshing work: BUDGET meshes of the whole
                    # model (each mesh of the whole model meshes every area once)
                    ejob, _, _ = run(d, spec(ga={"preset": "guided",
                                                 "overrides": {"max_iterations": BUDGET}}))
                    eres = c.result("job.result", {"job": ejob})
                    # two stages in the same total budget: a global job of half of it, then
                    # each area from its best with the other half (a different seed, so the
                    # global stage is not the full global job's first half); once with the
                    # default divisions, once with every class fixed at the count the global
                    # stage's own size gives it ("matched" at that size)
                    hjob, _, _ = run(d, spec(seed=4, ga={"preset": "guided", "overrides": {
                        "max_iterations": n * BUDGET // 2}}))
                    hres = c.result("job.result", {"job": hjob})
                    half = {"preset": "guided", "overrides": {"max_iterations": BUDGET // 2}}
                    wjob, _, _ = run(d, spec(areas="each", warm_start=[hjob], ga=half))
                    wres = c.result("job.result", {"job": wjob, "mesh": "msh"})
                    mjob, _, _ = run(d, spec(areas={"select": "each", "divisions": "matched",
                                                    "size": set_size(hres["best"]["params"])},
                                             warm_start=[hjob], ga=half))
                    mres = c.result("job.result", {"job": mjob, "mesh": "msh"})
            finally:
                d.cleanup()
    finally:
        if slurm and slurm[1]:
            subprocess.run([os.path.join(ROOT, "scripts", "slurm-local"), "stop"],
                           capture_output=True)
    if WALL_ONLY:
        return walls_report(walls, slurm, why)
    gp = gres["best"]["params"]
    default = g["divisions"]
    classes = areas_of["classes"][1]["classes"]
    # the global set's own rules start from the classes plan (ceil(L / S) per class, the even
    # rule): the parities its curves keep do not depend on how the area job chose its counts
    base = areas_of["classes"][1]["list"]
    glob_classes = area_scores_of(gp, base, "classes", classes)
    rows = []
    for label, (r, a) in [("area job (%s)" % default, areas_of[default]),
                          ("two stages (%s)" % default, (wres, None)),
                          ("two stages (matched at the global stage's size)", (mres, None))]:
        share, same, tot, tglob = compare(
            "%s; global set: the conforming model it makes under the classes rule" % label,
            r["areas"]["areas"], glob_classes)
        rows.append((label + ", global under its own rule", share, same, tot, tglob))
        own = area_scores_of(gp, plan, "fixed", counts=assembled_counts(r["mesh"]["content"]))
        share, same, tot, tglob = compare(
            "%s; global set on the same counts" % label, r["areas"]["areas"], own)
        rows.append((label + ", global on the same counts", share, same, tot, tglob))
    # the same global set under the per-curve rule ("divisions": "areas": every curve by its
    # own length, not matched) and Gmsh's free mesher on every area: the model one global set
    # really makes, the comparison the target is about
    glob_curves = area_scores_of(gp, base, "curves", mapped=False)
    for label, r in [("area job (%s)" % default, areas_of[default][0]),
                     ("two stages (%s)" % default, wres)]:
        share, same, tot, tglob = compare(
            "%s; global set under the per-curve rule" % label, r["areas"]["areas"], glob_curves)
        rows.append((label + " against the global set under the per-curve rule", share, same,
                     tot, tglob))
    # what the counts could do: every class's count swept with structured grids throughout,
    # and what a free-meshed strip would cost where a row's class were split
    dres, dspec = areas_of[default]
    table, dcounts = dres["areas"]["areas"], assembled_counts(dres["mesh"]["content"])
    lengths = {t: length for t, length in topology["curves"]}
    at_job, at_best, best_total, per_class = count_ceiling(
        table, dspec["list"], dspec.get("classes", []), dcounts, lengths, glob_curves)
    for curves, now, best, won in per_class:
        print("class of curves %s: %d edges chosen, %d win the most of its areas (%d)"
              % (",".join(map(str, curves)), now, best, won))
    transitions = free_transitions(table, dspec["list"], dcounts, glob_curves, gp)
    for name, own, free, gl in transitions:
        print("%-12s structured %.4f, free with sides two edges apart %.4f, global %.4f"
              % (name, own, free, gl))
    structured = structured_transitions(table, dspec["list"], dcounts, glob_curves)
    for name, own, tr, gl in structured:
        print("%-12s structured %.4f, structured transition with sides two edges apart %.4f, "
              "global %.4f" % (name, own, tr, gl))
    ceiling = (at_job / len(table), at_best / len(table), best_total,
               sum(1 for _, _, free, gl in transitions if free < gl - 1e-12),
               len(transitions),
               sum(1 for _, _, tr, gl in structured if tr < gl - 1e-12), len(structured),
               min(tr for _, _, tr, _ in structured), max(tr for _, _, tr, _ in structured),
               min(own for _, own, _, _ in structured), max(own for _, own, _, _ in structured))
    carriers = sum(1 for a in areas_of["transitions"][1]["list"] if a.get("transition"))
    share, same, tot, tglob = compare(
        "area job (%s); global set of the same meshing work (%d meshes of the whole model) "
        "under the classes rule" % (default, BUDGET), areas_of[default][0]["areas"]["areas"],
        area_scores_of(eres["best"]["params"], base, "classes", classes))
    rows.append(("area job (%s) against a global set of its meshing work" % default, share,
                 same, tot, tglob))
    for div, rule in (("classes", "classes"), ("matched", None), ("areas", "curves"),
                      ("plan", None), ("free", "curves"), ("free", None), ("ceil", "curves"),
                      ("ceil", None), ("transitions", "curves")):
        if div == default:
            continue
        r, a = areas_of[div]
        glob = (glob_curves if rule == "curves" else
                area_scores_of(gp, base, rule, classes) if rule else
                area_scores_of(gp, a["list"], "fixed"))
        variant = div in ("free", "ceil", "transitions")
        name = {"free": "matched without structured grids",
                "ceil": "matched with ceil(L / S) counts",
                "transitions": "matched with transitions"}.get(div, "divisions " + div)
        if not rule and variant:
            glob = area_scores_of(gp, a["list"], "fixed", counts=assembled_counts(
                r["mesh"]["content"]), mapped=div != "free")
        share, same, tot, tglob = compare("%s; global set %s" % (
            name, "under the per-curve rule" if variant and rule else
            "under the same rule" if rule else "on the same counts"), r["areas"]["areas"], glob)
        rows.append(("%s%s" % (name, ", global under the per-curve rule" if variant and
                                rule else ""), share, same, tot, tglob))
    print("global job: %d meshes of the whole model in %.1f s; best whole-model score %.4f"
          % (gres["meshes"], gwall, gres["best"]["score"]))
    print("global stage of the two-stage run: %d meshes, best whole-model score %.4f"
          % (hres["meshes"], hres["best"]["score"]))
    for div, (r, a) in sorted(areas_of.items()):
        print("RESULT\tareas: divisions %s, four-curve areas whose opposite curves match\t%.2f"
              "\t-\tinfo" % (div, matched_share(r["mesh"]["content"], topology)))
    print("global set: %s" % json.dumps(gp, sort_keys=True))
    for row in rows[:4] + rows[6:8]:
        report(*row)
    print("RESULT\tareas: share better than the global set under the per-curve rule at the "
          "best count of each class, structured grids throughout (the job's counts: %.2f)\t%.2f"
          " (total %.4f)\t-\tinfo" % ceiling[:3])
    print("RESULT\tareas: areas still better than that global set when free-meshed with "
          "sides two edges apart (what splitting a class would cost)\t%d of %d\t-\tinfo"
          % ceiling[3:5])
    print("RESULT\tareas: areas still better than that global set as structured transitions "
          "with sides two edges apart (scores %.2f to %.2f; as grids %.2f to %.2f)\t%d of %d\t-"
          "\tinfo" % (ceiling[7:11] + ceiling[5:7]))
    print("RESULT\tareas: strips the plan gives a structured transition (\"transitions\": "
          "true)\t%d of %d\t-\tinfo" % (carriers, len(table)))
    for label, share, same, tot, tglob in rows[4:6] + rows[8:]:
        print("RESULT\tareas: %s: better share, ties, totals\t%.2f, %.2f, %.4f vs %.4f\t-\t"
              "info" % (label, share, same, tot, tglob))
    return 0 if COMPARE_ONLY else walls_report(walls, slurm, why)


if __name__ == "__main__":
    sys.exit(main())
