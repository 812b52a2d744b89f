#!/usr/bin/env python3
"""Integration test of area jobs (the paper's hollow fan blade, section 5.2): the real daemon
(daemon_test.py's Daemon) with real gmsh workers optimizes every area of data/fanblade.geo (a
curved 3D skin of 26 areas) on its own and delivers one mesh. Checks the assembled mesh
independently of the daemon's own check (no two nodes in one place, no edge of three elements,
open edges only on curves that bound one surface, the model's physical groups), that every
area's elements in it are its own best mesh, per-area progress in the watch, that a second
identical job meshes nothing (every area's rows found in the store), opposite sides of every
four-sided area on one count (the classes, chosen by areas or fixed; a planar grid all quads),
a closed OpenCASCADE
shell that assembles watertight, a resume after kill -9 mid-model, cancelling, the answers
against proto/schema, refusals, and the CLI's table and whole-model picture. Prints one line per case and
"area: N passed, M failed" (scripts/run-tests adds it up).
"""
import base64
import csv
import io
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from collections import Counter, defaultdict

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from daemon_test import ROOT, Daemon, Skip, kill9_during, run_cases  # noqa: E402

BLADE = os.path.join(ROOT, "data", "fanblade.geo")
BOX = os.path.join(ROOT, "tests", "data", "box_hole.geo")
SVG = "{http://www.w3.org/2000/svg}"


def area_spec(areas="each", budget=6, **over):
    # MeshAdapt (1) takes tens of seconds on the thin wall areas with their boundaries fixed:
    # the test keeps to the fast algorithms.
    spec = {"project": "area", "geometry": {"format": "geo", "content": open(BLADE).read()},
            "metric": {"size": 0.3, "max_edge": 0.3}, "areas": areas,
            "variables": [{"name": "Mesh.Algorithm", "values": [5, 6]},
                          {"name": "Mesh.RecombineAll"},
                          {"name": "Mesh.Smoothing", "min": 0, "max": 5},
                          {"name": "Mesh.MeshSizeMax", "relative": True, "min": 0.67,
                           "max": 1.5}],
            "ga": {"preset": "fast", "overrides": {"max_iterations": budget}}}
    spec.update(over)
    return spec


def parse_msh41(text):
    """Nodes {tag: xyz}, elements [(type, entity_dim, entity_tag, [node tags])], physical
    names {(dim, tag): name}, entities' physical tags {(dim, tag): [phys]} of an ASCII MSH 4.1."""
    lines = text.split("\n")
    nodes, elems, names, ent_phys = {}, [], {}, {}
    i = 0
    while i < len(lines):
        h = lines[i].strip()
        if h == "$PhysicalNames":
            n = int(lines[i + 1])
            for k in range(n):
                dim, tag, name = lines[i + 2 + k].split(" ", 2)
                names[(int(dim), int(tag))] = name.strip().strip('"')
            i += n + 2
        elif h == "$Entities":
            counts = [int(x) for x in lines[i + 1].split()]
            j = i + 2
            for dim, cnt in enumerate(counts):
                for _ in range(cnt):
                    f = lines[j].split()
                    tag = int(f[0])
                    k = 4 if dim == 0 else 7
                    nphys = int(f[k])
                    ent_phys[(dim, tag)] = [int(x) for x in f[k + 1:k + 1 + nphys]]
                    j += 1
            i = j
        elif h == "$Nodes":
            nblocks = int(lines[i + 1].split()[0])
            j = i + 2
            for _ in range(nblocks):
                _, _, _, n = (int(x) for x in lines[j].split())
                tags = [int(lines[j + 1 + k]) for k in range(n)]
                for k, t in enumerate(tags):
                    nodes[t] = tuple(float(x) for x in lines[j + 1 + n + k].split()[:3])
                j += 1 + 2 * n
            i = j
        elif h == "$Elements":
            nblocks = int(lines[i + 1].split()[0])
            j = i + 2
            for _ in range(nblocks):
                edim, etag, etype, n = (int(x) for x in lines[j].split())
                for k in range(n):
                    f = [int(x) for x in lines[j + 1 + k].split()]
                    elems.append((etype, edim, etag, f[1:]))
                j += 1 + n
            i = j
        else:
            i += 1
    return nodes, elems, names, ent_phys


def check_conforming(msh, topology, closed=False):
    """The assembled mesh conforms: asserted from the MSH text alone and the model's topology
    (`closed`: a closed shell, which has no open edge at all)."""
    nodes, elems, names, ent_phys = parse_msh41(msh)
    # no two nodes in one place
    where = Counter(tuple(round(c, 7) for c in xyz) for xyz in nodes.values())
    dup = [p for p, n in where.items() if n > 1]
    assert not dup, "%d duplicate node positions, e.g. %s" % (len(dup), dup[:3])
    # every element edge used by one or two surface elements
    edges = Counter()
    for etype, edim, etag, ns in elems:
        if edim == 2:
            k = 3 if etype == 2 else 4
            for a in range(k):
                edges[tuple(sorted((ns[a], ns[(a + 1) % k])))] += 1
    assert max(edges.values()) <= 2, "an edge of three elements"
    # an open edge lies on a curve that bounds exactly one surface
    bounding = defaultdict(set)
    for tag, curves in topology["surfaces"]:
        for c in curves:
            bounding[abs(c)].add(tag)
    curve_of = {}
    for etype, edim, etag, ns in elems:
        if edim == 1:
            curve_of[tuple(sorted(ns[:2]))] = etag
    open_edges = [e for e, n in edges.items() if n == 1]
    assert bool(open_edges) != closed, "%d open edges" % len(open_edges)
    for e in open_edges:
        assert e in curve_of, "open edge %s on no curve: a gap inside the model" % (e,)
        assert len(bounding[curve_of[e]]) == 1, \
            "open edge on curve %d, which bounds %s" % (curve_of[e], bounding[curve_of[e]])
    interior = [e for e, n in edges.items() if n == 2]
    return nodes, elems, names, ent_phys, len(interior), len(open_edges)


def run_area_job(c, spec, timeout=900):
    r = c.result("job.submit", spec)
    job = r["job"]
    progress, done = c.wait_done(job, timeout=timeout)
    return job, progress, done


def case_each_area_optimized_and_assembled_conforming(d):
    c = d.client()
    check = c.result("geometry.check", {"geometry": area_spec()["geometry"]})
    topology = check["geometry"]["topology"]
    assert len(topology["surfaces"]) == 26 and len(topology["curves"]) == 67, \
        (len(topology["surfaces"]), len(topology["curves"]))
    # the free mesher on every area: a structured grid ("mapped", the default) is nearly the
    # same mesh under any parameters, and this case shows each area's own parameters applied
    job, progress, done = run_area_job(c, area_spec(areas={"select": "each", "mapped": False}))
    assert done["state"] == "done" and done["stop_reason"] == "areas_assembled", done
    # per-area progress in the watch: notifications of many areas, each naming its area
    seen = {p["area"]["surface"] for p in progress if "area" in p}
    assert len(seen) >= 20, seen
    assert all(p["job"] == job for p in progress), progress[:2]
    res = c.result("job.result", {"job": job, "mesh": "msh"})
    table = res["areas"]
    assert len(table["areas"]) == 26, table
    assert all(a["state"] == "done" and isinstance(a["score"], float) for a in table["areas"])
    names = {a["name"] for a in table["areas"]}
    assert {"wall1_0", "cavity3_1", "leading_0", "trailing_1"} <= names, names
    # the model's total is the area-weighted mean, and the job's best_score
    tot = sum(a["score"] * a["area"] for a in table["areas"]) / sum(a["area"] for a in
                                                                    table["areas"])
    assert abs(tot - table["total"]) < 1e-9 * abs(tot), (tot, table["total"])
    assert abs(done["best_score"] - tot) < 1e-6 * abs(tot), (done, tot)
    assert table["total"] <= table["default_total"] + 1e-12, table
    assert all(a["score"] <= a["default_score"] + 1e-12 for a in table["areas"]), table
    # once ended, the job's own progress still sums its areas' (it meshes nothing itself)
    got = c.result("job.get", {"job": job})["progress"]
    rows = [c.result("job.get", {"job": a["job"]})["progress"] for a in table["areas"]]
    for k in ("evaluations", "meshes", "cached", "failures"):
        assert got[k] == sum(r[k] for r in rows), (k, got[k], [r[k] for r in rows])
    assert got["evaluations"] >= 26, got
    listed = next(j for j in c.result("job.list", {})["jobs"] if j["job"] == job)
    assert listed["progress"]["evaluations"] == got["evaluations"], listed
    # the daemon's own check and an independent one on the MSH it delivered
    conf = table["conformity"]
    assert conf["duplicate_nodes"] == 0 and conf["edges_over_two"] == 0 and \
        conf["open_shared"] == 0 and conf["open_off_curves"] == 0, conf
    nodes, elems, pnames, ent_phys, interior, open_n = check_conforming(
        res["mesh"]["content"], topology)
    assert interior > 2 * open_n, (interior, open_n)
    # the model's physical groups, each area's surface in its own group and in its family's
    assert "walls" in pnames.values() and "cavity2_0" in pnames.values(), pnames
    by_name = {v: k for k, v in pnames.items()}
    wall = next(a for a in table["areas"] if a["name"] == "wall1_0")
    assert by_name["walls"][1] in ent_phys[(2, wall["surface"])], ent_phys[(2, wall["surface"])]
    # every area's elements in the model are its own best mesh (its own parameters applied):
    # the element counts match each area's best breakdown, and the best parameters differ
    # between areas that need different settings
    per_surface = Counter(etag for _, edim, etag, _ in elems if edim == 2)
    for a in table["areas"]:
        assert per_surface[a["surface"]] == a["breakdown"]["elements"], \
            (a["name"], per_surface[a["surface"]], a["breakdown"]["elements"])
    distinct = {json.dumps(a["params"], sort_keys=True) for a in table["areas"]}
    assert len(distinct) >= 2, distinct
    # the areas' own jobs: each an ordinary job with its area's spec
    a0 = c.result("job.get", {"job": table["areas"][0]["job"]})
    assert a0["state"] == "done", a0


def case_areas_choose_their_curves_and_neighbours_take_them(d):
    # an area of the first wave divides the curves it chooses by its own size; a neighbour of
    # a later wave meshes its boundary with exactly those counts; the model still conforms
    c = d.client()
    topology = c.result("geometry.check",
                        {"geometry": area_spec()["geometry"]})["geometry"]["topology"]
    spec = area_spec(areas={"select": "each", "curves": {"5": 22}, "divisions": "areas"})
    spec["variables"].append({"name": "Mesh.MeshSizeFactor", "min": 0.5, "max": 2})
    job, _, done = run_area_job(c, spec)
    assert done["state"] == "done", done
    g = c.result("job.get", {"job": job})["spec"]["areas"]
    assert g["divisions"] == "areas", g
    plan = {a["surface"]: a for a in g["list"]}
    assert {a["wave"] for a in g["list"]} >= {0, 1}, [a["wave"] for a in g["list"]]
    chooser = {}
    for a in g["list"]:
        assert 5 not in a["free"], a  # the user's count stays fixed
        for t in a["free"]:
            assert t not in chooser, (t, chooser[t], a["surface"])
            chooser[t] = a["surface"]
    # each area's own job holds the counts its boundary was meshed with
    res = c.result("job.result", {"job": job, "mesh": "msh"})
    final = {}
    for a, cid in zip(g["list"], g["jobs"]):
        child = c.result("job.get", {"job": cid})["spec"]["area"]
        assert "pending" not in child, child
        final[a["surface"]] = dict((t, n) for t, n in child["curves"])
    _, elems, _, _ = parse_msh41(res["mesh"]["content"])
    lines = Counter(etag for _, edim, etag, _ in elems if edim == 1)
    changed = 0
    for t, s in chooser.items():
        nodes = lines[t] + 1  # what the chooser's best mesh put on it
        for surface, curves in final.items():
            if t in curves and surface != s:
                # a neighbour's boundary uses the chooser's count, not the plan's
                assert curves[t] == nodes, (t, s, surface, curves[t], nodes)
        changed += nodes != g["curves"][str(t)]
        assert (nodes - g["curves"][str(t)]) % 2 == 0, (t, nodes, g["curves"][str(t)])
    assert lines[5] + 1 == 22, lines[5]
    assert changed > 0, "no area chose other counts than the plan's"
    conf = res["areas"]["conformity"]
    assert conf["duplicate_nodes"] == 0 and conf["edges_over_two"] == 0 and \
        conf["open_shared"] == 0 and conf["open_off_curves"] == 0, conf
    check_conforming(res["mesh"]["content"], topology)
    # every area's boundary stays even (quads): the plan's parity, steps of two
    for surface, curves in final.items():
        assert sum(n - 1 for n in curves.values()) % 2 == 0, (surface, curves)
    # "plan" keeps every count the plan's: no waves, nothing chosen
    spec["areas"]["divisions"] = "plan"
    job2 = c.result("job.submit", spec)["job"]
    g2 = c.result("job.get", {"job": job2})["spec"]["areas"]
    assert all("free" not in a and "pending" not in a for a in g2["list"]), g2["list"][0]
    c.result("job.cancel", {"job": job2})


def classes_job(c, geo, divisions=None):
    """An area job on `geo` (`divisions`, else the default, "matched"), recombined, each area's
    size a variable: the model's topology, the job and its spec.areas once it is done."""
    topology = c.result("geometry.check", {"geometry": geo})["geometry"]["topology"]
    spec = area_spec(geometry=geo, fixed={"Mesh.RecombineAll": 1},
                     areas={"select": "each", "divisions": divisions} if divisions else "each")
    spec["variables"] = [v for v in spec["variables"] if v["name"] != "Mesh.RecombineAll"]
    spec["variables"].append({"name": "Mesh.MeshSizeFactor", "min": 0.5, "max": 2})
    job, _, done = run_area_job(c, spec)
    assert done["state"] == "done", done
    g = c.result("job.get", {"job": job})["spec"]["areas"]
    assert g["divisions"] == (divisions or "matched"), g["divisions"]
    return topology, job, g


def case_classes_give_opposite_sides_one_count(d):
    # "divisions": "classes": every four-sided area's opposite sides take one count (a class of
    # curves across the model), chosen by the class's first area under its own size and taken
    # by the others; the model conforms and is all quads
    c = d.client()
    topology, job, g = classes_job(c, area_spec()["geometry"], "classes")
    # the blade: one class per span segment's spanwise curves, one per strip's chordwise ones
    assert len(g["classes"]) == 15, [k["curves"] for k in g["classes"]]
    assert {a["wave"] for a in g["list"]} == {0, 1, 2}, [a["wave"] for a in g["list"]]
    res = c.result("job.result", {"job": job, "mesh": "msh"})
    _, elems, _, _ = parse_msh41(res["mesh"]["content"])
    lines = Counter(etag for _, edim, etag, _ in elems if edim == 1)
    four = [(s, b) for s, b in topology["surfaces"] if len(b) == 4]
    assert len(four) == 26
    for surface, b in four:
        assert lines[abs(b[0])] == lines[abs(b[2])] and lines[abs(b[1])] == lines[abs(b[3])], \
            (surface, [lines[abs(t)] for t in b])
    for k in g["classes"]:
        assert len({lines[t] for t in k["curves"]}) == 1, (k, [lines[t] for t in k["curves"]])
    # some class was chosen other than the plan's count: the areas' own sizes decided
    assert any(lines[k["curves"][0]] + 1 != k["nodes"] for k in g["classes"]), g["classes"]
    conf = res["areas"]["conformity"]
    assert conf["duplicate_nodes"] == 0 and conf["edges_over_two"] == 0 and \
        conf["open_shared"] == 0 and conf["open_off_curves"] == 0, conf
    check_conforming(res["mesh"]["content"], topology)


GRID = """// a planar 3 x 2 grid of rectangles of unequal widths and heights
xs[] = {0, 1.0, 1.45, 2.75};
ys[] = {0, 0.8, 2.5};
For j In {0 : 2}
  For i In {0 : 3}
    p[j * 4 + i] = newp; Point(p[j * 4 + i]) = {xs[i], ys[j], 0};
  EndFor
EndFor
For j In {0 : 2}
  For i In {0 : 2}
    h[j * 3 + i] = newl; Line(h[j * 3 + i]) = {p[j * 4 + i], p[j * 4 + i + 1]};
  EndFor
EndFor
For j In {0 : 1}
  For i In {0 : 3}
    v[j * 4 + i] = newl; Line(v[j * 4 + i]) = {p[j * 4 + i], p[(j + 1) * 4 + i]};
  EndFor
EndFor
For j In {0 : 1}
  For i In {0 : 2}
    cl = newll;
    Curve Loop(cl) = {h[j * 3 + i], v[j * 4 + i + 1], -h[(j + 1) * 3 + i], -v[j * 4 + i]};
    s = news; Plane Surface(s) = {cl};
  EndFor
EndFor
"""


def case_a_grid_of_rectangles_is_all_quads_with_one_count_per_class(d):
    # the default divisions ("matched") on a small planar model: a column's horizontal curves
    # and a row's vertical ones each take one count, so every area meshes to quads only
    c = d.client()
    topology, job, g = classes_job(c, {"format": "geo", "content": GRID})
    assert sorted(len(k["curves"]) for k in g["classes"]) == [3, 3, 3, 4, 4], g["classes"]
    res = c.result("job.result", {"job": job, "mesh": "msh"})
    _, elems, _, _, _, _ = check_conforming(res["mesh"]["content"], topology)
    lines = Counter(etag for _, edim, etag, _ in elems if edim == 1)
    for surface, b in topology["surfaces"]:
        assert lines[abs(b[0])] == lines[abs(b[2])] and lines[abs(b[1])] == lines[abs(b[3])], \
            (surface, [lines[abs(t)] for t in b])
    tri = [(a["name"], a["breakdown"]["triangles"], a["params"]) for a in res["areas"]["areas"]
           if a["breakdown"]["triangles"]]
    assert not tri, tri
    assert all(etype == 3 for etype, edim, _, _ in elems if edim == 2), \
        Counter(etype for etype, edim, _, _ in elems if edim == 2)
    # matched sides are mapped: every area is the structured grid of its sides' counts
    quads = Counter(etag for _, edim, etag, _ in elems if edim == 2)
    for surface, b in topology["surfaces"]:
        assert quads[surface] == lines[abs(b[0])] * lines[abs(b[1])], \
            (surface, quads[surface], [lines[abs(t)] for t in b])


ROW = """// a planar row of strips 1.2 long sharing their long sides: twelve 0.1 wide, one 3.0 wide
xs[] = {0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 4.2};
For i In {0 : 13}
  b[i] = newp; Point(b[i]) = {xs[i], 0, 0};
  t[i] = newp; Point(t[i]) = {xs[i], 1.2, 0};
  l[i] = newl; Line(l[i]) = {b[i], t[i]};
EndFor
For i In {0 : 12}
  lb = newl; Line(lb) = {b[i], b[i + 1]};
  lt = newl; Line(lt) = {t[i + 1], t[i]};
  cl = newll; Curve Loop(cl) = {lb, l[i + 1], lt, -l[i]};
  s = news; Plane Surface(s) = {cl};
EndFor
"""


def case_transitions_split_a_row_and_the_model_conforms(d):
    # "transitions": the thin strips of the row take finer spanwise cells than the wide one,
    # a strip between them carries a structured transition (its long sides an even number of
    # edges apart), and the assembled model is all quads and conforms
    c = d.client()
    geo = {"format": "geo", "content": ROW}
    topology = c.result("geometry.check", {"geometry": geo})["geometry"]["topology"]
    spec = area_spec(geometry=geo, fixed={"Mesh.RecombineAll": 1},
                     areas={"select": "each", "transitions": True})
    spec["variables"] = [v for v in spec["variables"] if v["name"] != "Mesh.RecombineAll"]
    job, _, done = run_area_job(c, spec)
    assert done["state"] == "done", done
    g = c.result("job.get", {"job": job})["spec"]["areas"]
    carriers = [a for a in g["list"] if a.get("transition")]
    assert carriers, [a["curves"] for a in g["list"]]
    res = c.result("job.result", {"job": job, "mesh": "msh"})
    conf = res["areas"]["conformity"]
    assert conf["duplicate_nodes"] == 0 and conf["edges_over_two"] == 0 and \
        conf["open_shared"] == 0 and conf["open_off_curves"] == 0, conf
    _, elems, _, _, _, _ = check_conforming(res["mesh"]["content"], topology)
    assert all(etype == 3 for etype, edim, _, _ in elems if edim == 2), \
        Counter(etype for etype, edim, _, _ in elems if edim == 2)
    lines = Counter(etag for _, edim, etag, _ in elems if edim == 1)
    quads = Counter(etag for _, edim, etag, _ in elems if edim == 2)
    for a in carriers:
        (bottom, _), (right, _), (top, _), (left, _) = a["curves"]
        nf, nm = sorted((lines[abs(left)], lines[abs(right)]))
        assert lines[abs(bottom)] == lines[abs(top)] and nm > nf and (nm - nf) % 2 == 0, \
            [lines[abs(t)] for t, _ in a["curves"]]
        # the 1-to-3 templates: a column of nf - k cells and k templates of 4, then nm rows
        k, m = (nm - nf) // 2, lines[abs(bottom)]
        assert quads[a["surface"]] == nf - k + 4 * k + (m - 1) * nm, \
            (a["surface"], quads[a["surface"]], nf, nm, m)
    # the rest are grids
    for surface, b in topology["surfaces"]:
        if surface not in {a["surface"] for a in carriers}:
            assert quads[surface] == lines[abs(b[0])] * lines[abs(b[1])], surface


def case_second_job_reuses_every_area(d):
    c = d.client()
    job1, _, done1 = run_area_job(c, area_spec(areas=["walls", 69]))
    assert done1["state"] == "done", done1
    r1 = c.result("job.result", {"job": job1})
    assert len(r1["areas"]["areas"]) == 11, r1["areas"]
    assert r1["meshes"] > 0, r1
    job2, _, done2 = run_area_job(c, area_spec(areas=["walls", 69]))
    r2 = c.result("job.result", {"job": job2})
    assert done2["state"] == "done", done2
    # every candidate of every area was found in the store: nothing meshed again
    assert r2["meshes"] == 0 and r2["cached"] >= r1["meshes"], (r1["meshes"], r2)
    assert abs(r2["areas"]["total"] - r1["areas"]["total"]) < 1e-12, (r1["areas"], r2["areas"])
    # a job with other node counts on an area's curve does not reuse that area's rows
    wall = next(a for a in r1["areas"]["areas"] if a["name"] == "wall1_0")
    spec = area_spec(areas={"select": [wall["surface"]], "curves": {"5": 22, "7": 22}})
    job3, _, done3 = run_area_job(c, spec)
    r3 = c.result("job.result", {"job": job3})
    assert done3["state"] == "done" and r3["meshes"] > 0, r3
    g = c.result("job.get", {"job": job3})
    curves = dict((str(t), n) for t, n in g["spec"]["areas"]["list"][0]["curves"])
    assert curves["5"] == 22 and curves["7"] == 22, curves


def case_changed_model_starts_each_area_from_the_same_area_before(d):
    # the design iteration: the next variant of the blade (one wall wider, so other bytes and
    # no clone in common) starts each area from what worked for it in the first
    c = d.client()
    job1, _, done1 = run_area_job(c, area_spec(areas=["walls"]))
    assert done1["state"] == "done", done1
    first = {a["name"]: a for a in c.result("job.result", {"job": job1})["areas"]["areas"]}
    changed = open(BLADE).read().replace("1.4, 1.65,", "1.4, 1.7,")
    assert changed != open(BLADE).read()
    job2, _, done2 = run_area_job(c, area_spec(
        areas=["walls"], geometry={"format": "geo", "content": changed}, warm_start=[job1]))
    assert done2["state"] == "done", done2
    g = c.result("job.get", {"job": job2})
    assert g["spec"]["warm_start"] == [] and g["spec"]["areas"]["warm_start"] == [job1], g["spec"]
    for name, cid in zip((a["name"] for a in g["spec"]["areas"]["list"]),
                         g["spec"]["areas"]["jobs"]):
        child = c.result("job.get", {"job": cid})
        assert child["spec"]["warm_start"] == [first[name]["job"]], (name, child["spec"])


def case_resume_after_kill9_mid_model(d):
    c = d.client()
    job = c.result("job.submit", area_spec(areas={"select": ["cavities"], "divisions": "classes"},
                                           budget=8))["job"]
    c = kill9_during(d, c, job, 20)
    _, done = c.wait_done(job, timeout=900)
    assert done["state"] == "done", done
    res = c.result("job.result", {"job": job, "mesh": "msh"})
    assert len(res["areas"]["areas"]) == 12, res["areas"]
    # a tip cavity takes its chordwise class from its root cavity: the second wave waited
    # across the restart
    plan = c.result("job.get", {"job": job})["spec"]["areas"]["list"]
    assert {a["wave"] for a in plan} == {0, 1}, [a["wave"] for a in plan]
    conf = res["areas"]["conformity"]
    assert conf["duplicate_nodes"] == 0 and conf["open_shared"] == 0, conf
    assert "resumed" in d.tail(), d.tail()


def case_answers_match_the_documented_schemas(d):
    from protocol_test import Checked  # noqa: E402
    c, v = d.client(), Checked()
    v.result(c, "geometry.check", {"geometry": area_spec()["geometry"]})
    job = v.result(c, "job.submit", area_spec(areas=["walls"], budget=4))["job"]
    v.result(c, "job.get", {"job": job})
    done = v.watch_to_end(c, job)
    assert done["state"] == "done", done
    v.result(c, "job.get", {"job": job})
    v.result(c, "job.list", {"project": "area"})
    res = v.result(c, "job.result", {"job": job, "mesh": "vtu"})
    assert res["mesh"]["format"] == "vtu", res["mesh"]["format"]
    v.result(c, "job.result", {"job": res["areas"]["areas"][0]["job"]})
    v.error(c, "job.submit", area_spec(areas=["no_such_group"]))
    assert not v.problems, "\n  ".join([""] + v.problems)
    assert {"job.progress", "job.done", "job.result", "geometry.check"} <= v.seen, v.seen


def case_cancel_cancels_every_area(d):
    c = d.client()
    job = c.result("job.submit", area_spec(budget=40))["job"]
    # while it runs, its progress counts its areas' evaluations
    deadline = time.time() + 120
    while time.time() < deadline:
        g = c.result("job.get", {"job": job})
        if g["progress"]["meshes"] > 0:
            break
        time.sleep(0.05)
    assert g["state"] == "running" and g["progress"]["meshes"] > 0, g
    assert g["progress"]["max_iterations"] == 26 * 40, g["progress"]
    # the area job and its 26 areas count as one job against max_jobs_per_project (16)
    other = c.result("job.submit", area_spec(areas=["walls"], budget=40))["job"]
    c.result("job.cancel", {"job": other})
    c.result("job.cancel", {"job": job})
    _, done = c.wait_done(job)
    assert done["state"] == "cancelled" and done["stop_reason"] == "cancelled", done
    g = c.result("job.get", {"job": job})
    areas = g["spec"]["areas"]["jobs"]
    assert len(areas) == 26, areas
    for a in areas:
        assert c.result("job.get", {"job": a})["state"] == "cancelled", a


def case_closed_occ_shell_with_a_hole_is_watertight(d):
    closed_shell_watertight(d, {"format": "geo", "content": open(BOX).read()})


def case_brep_shell_is_watertight_too(d):
    # the same shell as BREP, written by the gmsh program from tests/data/box_hole.geo
    tmp = tempfile.mkdtemp(prefix="area-brep-")
    brep = os.path.join(tmp, "box_hole.brep")
    try:
        subprocess.run(["gmsh", "-0", BOX, "-o", brep], capture_output=True, timeout=60,
                       check=True)
    except (OSError, subprocess.SubprocessError) as e:
        raise Skip("no gmsh program to write the BREP: %s" % e)
    closed_shell_watertight(d, {"format": "brep", "content_base64":
                                base64.b64encode(open(brep, "rb").read()).decode()})


def closed_shell_watertight(d, geo):
    c = d.client()
    topology = c.result("geometry.check", {"geometry": geo})["geometry"]["topology"]
    assert len(topology["surfaces"]) == 7, topology
    job, _, done = run_area_job(c, area_spec(geometry=geo, metric={"size": 0.1}))
    assert done["state"] == "done", done
    res = c.result("job.result", {"job": job, "mesh": "msh"})
    assert len(res["areas"]["areas"]) == 7, res["areas"]
    conf = res["areas"]["conformity"]
    assert conf["open_edges"] == 0 and conf["duplicate_nodes"] == 0, conf
    _, _, names, _, interior, open_n = check_conforming(res["mesh"]["content"], topology,
                                                        closed=True)
    assert open_n == 0 and interior > 0, (open_n, interior)
    # a BREP carries no physical groups; the .geo's come through
    assert ("hole" in names.values()) == (geo["format"] == "geo"), names
    # every face's boundary even: quads only (paper section 2: a triangle is a penalty)
    assert all(a["breakdown"]["triangles"] == 0 for a in res["areas"]["areas"]), \
        [a["breakdown"]["triangles"] for a in res["areas"]["areas"]]


def case_refusals(d):
    c = d.client()
    e = c.error("job.submit", area_spec(areas=["no_such_group"]))
    assert e["code"] == -32602 and "no_such_group" in e["message"], e
    e = c.error("job.submit", area_spec(areas=[9999]))
    assert e["code"] == -32602 and "9999" in e["message"], e
    e = c.error("job.submit", area_spec(metric={}))
    assert e["code"] == -32602 and "metric.size" in e["message"], e
    e = c.error("job.submit", area_spec(areas="some"))
    assert e["code"] == -32602 and e["data"]["field"] == "params.areas", e
    e = c.error("job.submit", area_spec(areas={"select": "each", "curves": {"5": 1}}))
    assert e["code"] == -32602, e


def case_cli_table_and_whole_model_picture(d):
    out = tempfile.mkdtemp(prefix="area-cli-")
    r = d.cli("submit", BLADE, "--areas", "wall1_0,wall2_0,cavity2_0", "--size", "0.3",
              "--max-edge", "0.3", "--var", "Mesh.Algorithm=5,6", "--var", "Mesh.RecombineAll",
              "--preset", "fast", "--max-iterations", "4", "--watch", timeout=600)
    assert "area wall1_0" in r.stdout or "area wall2_0" in r.stdout, r.stdout[-2000:]
    job = int(r.stdout.split("job ", 1)[1].split()[0])
    svg = os.path.join(out, "areas.svg")
    msh = os.path.join(out, "model.msh")
    r = d.cli("result", str(job), "--mesh", msh, "--area-map", svg)
    assert "wall1_0" in r.stdout and "model total" in r.stdout, r.stdout
    assert "0 duplicate nodes" in r.stdout, r.stdout
    # the parameters the areas set differently are shown side by side
    areas = json.loads(d.cli("result", str(job), "--json").stdout)["areas"]["areas"]
    differ = [k for k in areas[0]["params"] if len({a["params"][k] for a in areas}) > 1]
    assert ("parameters that differ between areas" in r.stdout) == bool(differ), r.stdout
    for k in differ:
        assert k.replace("Mesh.", "")[:14] in r.stdout, (k, r.stdout)
    root = ET.parse(svg).getroot()
    polys = [p for p in root.iter(SVG + "polygon") if "area" in p.get("class", "").split()]
    model = next(g for g in root.iter(SVG + "g") if g.get("class") == "model")
    assert model.get("data-view") == "isometric", model.attrib
    assert len(polys) == int(model.get("data-elements")), len(polys)
    assert {p.get("data-area") for p in polys} == {"73", "75", "77"}, \
        {p.get("data-area") for p in polys}
    worst = [t for t in root.iter(SVG + "text") if t.get("class") == "worst-label"]
    assert len(worst) == 3, len(worst)
    assert os.path.getsize(msh) > 1000
    # the history names each evaluation's area, and keeps one area by its name or its tag
    rows = list(csv.DictReader(io.StringIO(d.cli("history", BLADE, "--csv", "--limit",
                                                 "10000").stdout)))
    named = {r["area_name"] for r in rows if r["area"]}
    assert {"wall1_0", "wall2_0", "cavity2_0"} <= named, named
    wall = next(a for a in areas if a["name"] == "wall1_0")
    for key in ("wall1_0", str(wall["surface"])):
        one = list(csv.DictReader(io.StringIO(d.cli("history", BLADE, "--csv", "--area",
                                                    key).stdout)))
        assert one and all(r["area_name"] == "wall1_0" for r in one), (key, one[:3])
        assert all(r["area"] == str(wall["surface"]) for r in one), one[:3]


CASES = [case_refusals, case_answers_match_the_documented_schemas, case_cancel_cancels_every_area,
         case_each_area_optimized_and_assembled_conforming,
         case_closed_occ_shell_with_a_hole_is_watertight, case_brep_shell_is_watertight_too,
         case_second_job_reuses_every_area,
         case_areas_choose_their_curves_and_neighbours_take_them,
         case_classes_give_opposite_sides_one_count,
         case_a_grid_of_rectangles_is_all_quads_with_one_count_per_class,
         case_transitions_split_a_row_and_the_model_conforms,
         case_changed_model_starts_each_area_from_the_same_area_before,
         case_resume_after_kill9_mid_model, case_cli_table_and_whole_model_picture]


def main():
    return run_cases("area", CASES, sys.argv[1:])


if __name__ == "__main__":
    assert os.path.exists(BLADE)
    sys.exit(main())
