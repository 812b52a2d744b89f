#!/usr/bin/env python3
"""Integration test of the `meshtune` command line against the real daemon (daemon_test.py's
Daemon, real gmsh workers): what submit's options become in the daemon's normalized spec
(job.get), --set on a recommended variable, --metric files, history --csv best first under a
given metric, result's term rows adding up to the totals, and every --help naming only
options the command takes.
Prints one line per case and "cli: N passed, M failed" (scripts/run-tests adds it up).
"""
import csv
import io
import json
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from daemon_test import FILLET, ROOT, Daemon, run_cases  # noqa: E402

# Small budgets: what is checked is the mapping of options, not the search.
SMALL = ["--preset", "fast", "--max-iterations", "12", "--ga", "initial_population=6",
         "--ga", "population=4"]


def submit(d, *args):
    r = d.cli("submit", FILLET, "--json", *args)
    return json.loads(r.stdout)["job"]


def spec_of(c, job):
    return c.result("job.get", {"job": job})["spec"]


def write(d, name, text):
    path = os.path.join(d.state, name)
    with open(path, "w") as f:
        f.write(text)
    return path


def case_submit_options_reach_the_normalized_spec(d):
    c = d.client()
    # every ga.overrides field but the three of SMALL, each away from the fast preset's value
    ga_set = {"selection": "tournament", "tournament_size": 3, "stratified": False,
              "crossover": 0.7, "converge_n": 0, "max_generations": 5, "mutation": 0.05,
              "converge_tol": 0.001, "clone_retries": 2, "guided": 3, "surrogate": "gp",
              "acquisition": "climb", "endgame": 0.25, "trust_region": True,
              "explore": "basins", "sweep": "hold", "inert": True,
              "global_box": 0.1}
    ga_args = []
    for k, v in ga_set.items():
        ga_args += ["--ga", "%s=%s" % (k, json.dumps(v).strip('"'))]
    job = submit(d, *SMALL, *ga_args, "--size", "0.1", "--max-edge", "2S",
                 "--var", "Mesh.MeshSizeMax=0.67S:1.5S", "--var", "Mesh.MeshSizeFactor=0.5:2",
                 "--var", "Mesh.Algorithm=1,6", "--set", "Mesh.Smoothing=3",
                 "--weights", "pattern=5,count=0.5", "--typical", "aspect_ratio_mean=1.4",
                 "--seed", "4")
    spec = spec_of(c, job)
    ga = spec["ga"]
    assert ga["preset"] == "fast" and ga["max_iterations"] == 12, ga
    assert (ga["initial_population"], ga["population"]) == (6, 4), ga
    assert {k: ga[k] for k in ga_set} == ga_set, ga
    var = {v["name"]: v for v in spec["variables"]}
    assert list(var) == ["Mesh.MeshSizeMax", "Mesh.MeshSizeFactor", "Mesh.Algorithm"], var
    assert var["Mesh.MeshSizeMax"].get("relative") is True, var["Mesh.MeshSizeMax"]
    assert (var["Mesh.MeshSizeMax"]["min"], var["Mesh.MeshSizeMax"]["max"]) == (0.67, 1.5)
    assert var["Mesh.Algorithm"]["values"] == [1, 6], var["Mesh.Algorithm"]
    assert spec["fixed"]["Mesh.Smoothing"] == 3, spec["fixed"]
    m = spec["metric"]
    assert m["size"] == 0.1 and abs(m["max_edge"] - 0.2) < 1e-12, m
    assert m["weights"]["pattern"] == 5 and m["weights"]["count"] == 0.5, m["weights"]
    assert m["weights"]["quality"] == 2, m["weights"]  # left out: the default
    assert m["typical"]["aspect_ratio_mean"] == 1.4, m["typical"]
    assert spec["seed"] == 4, spec
    _, done = c.wait_done(job)
    assert done["state"] == "done", done
    res = c.result("job.result", {"job": job})
    assert res["meshes"] + res["cached"] <= 12, res
    result_rows_add_up(d, res)


def result_rows_add_up(d, res):
    """`meshtune result`: one row per entry of each breakdown's terms, adding up to the totals.
    Returns the labels of the rows."""
    out = d.cli("result", str(res["job"])).stdout
    totals = re.search(r"^total score\s+(\S+)\s+(\S+)$", out, re.M)
    assert totals, out
    rows = re.findall(r"^  (\S+) x\S+\s+(\S+)\s+(\S+)$", out, re.M)
    for col, key in ((0, "default"), (1, "best")):
        terms = res[key]["breakdown"]["terms"]
        labels = [t["name"] + ("[%d]" % t["region"] if "region" in t else "") for t in terms]
        shown = [r[0] for r in rows if r[col + 1] != "-"]
        assert sorted(shown) == sorted(labels), (key, shown, labels)
        total = sum(float(r[col + 1]) for r in rows if r[col + 1] != "-")
        assert abs(total - float(totals.group(col + 1))) < 1e-4 * max(1, total), (key, out)
    return [r[0] for r in rows]


def case_set_on_a_recommended_variable_tunes_the_rest(d):
    c = d.client()
    rec = [a for a in c.result("adapters.list")["adapters"] if a["name"] == "gmsh"][0]
    rec = [v["name"] for v in rec["recommended"]]
    assert "Mesh.MeshSizeMax" in rec and "Mesh.Algorithm" in rec, rec
    job = submit(d, *SMALL, "--size", "0.1", "--set", "Mesh.MeshSizeMax=1.2S",
                 "--set", "Mesh.Algorithm=6")
    spec = spec_of(c, job)
    names = [v["name"] for v in spec["variables"]]
    assert names == [n for n in rec if n not in ("Mesh.MeshSizeMax", "Mesh.Algorithm")], names
    assert abs(spec["fixed"]["Mesh.MeshSizeMax"] - 0.12) < 1e-12, spec["fixed"]
    assert spec["fixed"]["Mesh.Algorithm"] == 6, spec["fixed"]
    _, done = c.wait_done(job)
    assert done["state"] == "done", done
    best = c.result("job.result", {"job": job})["best"]["params"]
    assert best["Mesh.Algorithm"] == 6 and abs(best["Mesh.MeshSizeMax"] - 0.12) < 1e-12, best
    # --set of every recommended variable is a usage error, before anything is submitted.
    args = []
    for n in rec:
        args += ["--set", n + "=1"]
    r = d.cli("submit", FILLET, "--size", "0.1", *args, check=False)
    assert r.returncode == 1 and "every recommended variable" in r.stderr, (r.returncode,
                                                                            r.stderr)


def case_metric_file_with_regions_under_the_options(d):
    c = d.client()
    strip = os.path.join(ROOT, "tests", "data", "strip_regions.geo")
    settings = {"size": 0.2, "weights": "paper", "max_span_deg": 10,
                "regions": [{"kind": "thickness", "between": ["blade_left", "blade_right"],
                             "layers": 3, "weight": 2}]}
    path = write(d, "metric.json", json.dumps(settings))
    r = d.cli("submit", strip, "--json", *SMALL, "--metric", path, "--size", "0.1",
              "--weights", "pattern=4", "--var", "Mesh.MeshSizeFactor=0.5:2")
    job = json.loads(r.stdout)["job"]
    m = spec_of(c, job)["metric"]
    assert m["size"] == 0.1 and m["max_span_deg"] == 10, m
    # "paper" with pattern 4 over it
    assert m["weights"]["pattern"] == 4 and m["weights"]["triangle"] == 1, m["weights"]
    assert m["weights"]["resolution"] == 0, m["weights"]
    assert len(m["regions"]) == 1 and m["regions"][0]["layers"] == 3, m.get("regions")
    _, done = c.wait_done(job)
    assert done["state"] == "done", done
    labels = result_rows_add_up(d, c.result("job.result", {"job": job}))
    assert "thickness[0]" in labels, labels  # the regional term is a row of its own
    # A bad file or option is refused locally: exit 2 for the file, 1 for the option.
    bad = write(d, "bad.json", '{"regions": [{"kind": "thickness"}]}')
    r = d.cli("submit", strip, "--metric", bad, check=False)
    assert r.returncode == 2 and "metric.regions[0]" in r.stderr, (r.returncode, r.stderr)
    r = d.cli("submit", strip, "--ga", "population=0", check=False)
    assert r.returncode == 1 and "--ga population" in r.stderr, (r.returncode, r.stderr)
    r = d.cli("submit", strip, "--var", "Mesh.MeshSizeMax=0.67S:1.5", "--size", "0.1",
              check=False)
    assert r.returncode == 1 and "--var Mesh.MeshSizeMax" in r.stderr, (r.returncode,
                                                                        r.stderr)
    jobs = c.result("job.list")["jobs"]
    assert [j["job"] for j in jobs] == [job], jobs


def parse_csv(text):
    rows = list(csv.reader(io.StringIO(text)))
    assert rows and rows[0][:2] == ["score", "status"], rows[:1]
    return rows[0], rows[1:]


def case_history_csv_best_first_under_a_given_metric(d):
    c = d.client()
    for seed in ("1", "2"):
        job = submit(d, *SMALL, "--size", "0.1", "--seed", seed,
                     "--var", "Mesh.MeshSizeFactor=0.3:2", "--var", "Mesh.Algorithm=1,6",
                     "--var", "Mesh.MeshSizeFromCurvature=0:12")
        c.wait_done(job)
    metric = {"size": 0.05, "weights": {"count": 3}}
    full = c.result("history.query", {"geometry": {"format": "geo",
                                                   "content": open(FILLET).read()},
                                      "metric": metric, "limit": 10000})
    assert full["count"] >= 10, full["count"]
    header, rows = parse_csv(d.cli("history", FILLET, "--csv", "--size", "0.05", "--weights",
                                   "count=3", "--limit", "5").stdout)
    params = sorted(full["evaluations"][0]["params"])
    assert sorted(header[2:]) == params, header
    assert len(rows) == 5, rows
    scores = [float(r[0]) for r in rows if r[0] != ""]
    assert scores == sorted(scores), scores
    # The best five of them all, scored under the metric given, not the default one.
    best = sorted(e["score"] for e in full["evaluations"] if e["score"] is not None)[:5]
    assert all(abs(a - b) < 1e-9 * max(1, b) for a, b in zip(scores, best)), (scores, best)
    default = c.result("history.query", {"geometry": full["geometry"], "limit": 5})
    assert [e["score"] for e in default["evaluations"]] != scores, "the metric was not used"
    # Each row's parameters are its evaluation's.
    by_params = {json.dumps(e["params"], sort_keys=True): e for e in full["evaluations"]}
    for r in rows:
        p = {k: json.loads(v) for k, v in zip(header[2:], r[2:]) if v != ""}
        e = by_params.get(json.dumps(p, sort_keys=True))
        assert e is not None and e["status"] == r[1], r
    # By sha256 too, and the text output lists the same count.
    out = d.cli("history", full["geometry"], "--limit", "3").stdout
    assert len(out.strip().splitlines()) == 4, out


def options_in(text):
    return sorted(set(re.findall(r"(?<![\w-])(--[a-z][a-z-]*)", text)))


# A value each option takes, to ask whether the command knows the option at all.
VALUES = {"--var": "Mesh.Smoothing", "--set": "Mesh.Smoothing=1", "--ga": "population=4",
          "--weights": "paper", "--typical": "aspect_ratio_mean=1.4", "--order": "score",
          "--x": "Mesh.Smoothing=0:1:2", "--y": "Mesh.Algorithm=1:6:2",
          "--pairs": "Mesh.Smoothing=0:1,Mesh.MeshSizeFactor=0.5:1", "--color": "none",
          "--max-edge": "none", "--preset": "fast", "--adapter": "gmsh", "--format": "geo",
          "--metric": "/nonexistent.json", "--connect": "127.0.0.1:1",
          "--token-file": "/nonexistent", "--mesh": "/nonexistent/x.msh",
          "--default-mesh": "/nonexistent/x.msh", "--out": "/nonexistent/x.svg"}
FLAGS = {"--watch", "--json", "--csv", "--help"}
POSITIONAL = {"submit": [FILLET], "history": [FILLET], "study": [FILLET], "list": [],
              "adapters": [], "server": []}


def refused_as_unknown(d, cmd, opt):
    args = [cmd] + POSITIONAL.get(cmd, ["7"]) + [opt]
    if opt not in FLAGS:
        args.append(VALUES.get(opt, "1"))
    e = d.cli(*args, "--connect", "127.0.0.1:1", check=False, timeout=30)
    said = e.stderr.lower()
    return e.returncode == 1 and ("unknown option" in said or "unexpected" in said), e.stderr


def case_every_help_lists_exactly_the_options_the_command_takes(d):
    commands = ("submit", "watch", "status", "list", "cancel", "result", "history",
                "adapters", "server", "render", "plot", "compare", "study")
    helped = {}
    for cmd in commands:
        r = d.cli(cmd, "--help")
        assert r.stdout.startswith("usage: meshtune " + cmd), (cmd, r.stdout[:80])
        helped[cmd] = set(options_in(r.stdout)) - {"--help"}
    every = set().union(*helped.values())
    for cmd in commands:
        for opt in sorted(every):
            refused, said = refused_as_unknown(d, cmd, opt)
            # what the help lists is taken; what it does not list is refused
            assert refused == (opt not in helped[cmd]), (cmd, opt, said)
    # README's synopsis of submit, result and history names what their --help lists (the
    # options every daemon command takes are said once, below it).
    readme = open(os.path.join(ROOT, "README.md")).read()
    using = readme[readme.index("## Using it"):]
    using = using[:using.index("\n##", 3)]
    for cmd in ("submit", "result", "history"):
        block = re.search(r"meshtune %s .*?(?=\n    meshtune |\n\n)" % cmd, using, re.S)
        assert block, cmd
        synopsis = set(options_in(block.group(0)))
        assert synopsis == helped[cmd] - {"--connect", "--token-file", "--json"}, \
            (cmd, "README lists", sorted(synopsis), "--help", sorted(helped[cmd]))


CASES = [
    case_submit_options_reach_the_normalized_spec,
    case_set_on_a_recommended_variable_tunes_the_rest,
    case_metric_file_with_regions_under_the_options,
    case_history_csv_best_first_under_a_given_metric,
    case_every_help_lists_exactly_the_options_the_command_takes,
]


def main():
    return run_cases("cli", CASES, sys.argv[1:])


if __name__ == "__main__":
    sys.exit(main())
