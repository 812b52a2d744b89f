#!/usr/bin/env bash
# The README's main job as a user runs it: scripts/demo (the bundled fillet, a default job) and
# its area variant scripts/demo-blade (the bundled fan blade skin, an area job) on fresh state
# directories. Each must end with every result it announces written and openable: the meshes
# score with `meshtune score`, the pictures are well-formed SVG. The fillet's optimized mesh
# must be all quads and better than Gmsh's defaults, and a second fresh daemon must reproduce
# it exactly (same spec, same seed, same mesh bytes).
set -u
BUILD=${BUILD:-build}
export BUILD
MT="$BUILD/meshtune"
root=$(cd "$(dirname "$0")/../.." && pwd)
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fail() { echo "demo_test: $*" >&2; exit 1; }

svg_ok() { # FILE: a well-formed SVG document with something drawn in it
    python3 - "$1" <<'PY'
import sys, xml.etree.ElementTree as ET
root = ET.parse(sys.argv[1]).getroot()
assert root.tag.endswith("svg"), root.tag
assert sum(1 for _ in root.iter()) > 10, "nothing drawn"
PY
}

for run in 1 2; do
    DEMO_DIR="$tmp/fillet$run" && mkdir -p "$DEMO_DIR" && export DEMO_DIR
    "$root/scripts/demo" >"$tmp/fillet$run.out" 2>&1 ||
        { tail -n 30 "$tmp/fillet$run.out" >&2; fail "scripts/demo (run $run) failed"; }
done
out="$tmp/fillet1"
for f in fillet-best.msh fillet-default.msh fillet-compare.svg fillet-plot.svg; do
    [ -s "$out/$f" ] || fail "scripts/demo announced $f but did not write it"
done
svg_ok "$out/fillet-compare.svg" || fail "fillet-compare.svg is not a well-formed SVG picture"
svg_ok "$out/fillet-plot.svg" || fail "fillet-plot.svg is not a well-formed SVG picture"
grep -q "done (max_iterations)" "$tmp/fillet1.out" ||
    fail "the default job did not spend its budget: $(grep done "$tmp/fillet1.out")"
"$MT" score "$out/fillet-best.msh" --size 0.1 --json >"$tmp/best.json" ||
    fail "meshtune score cannot read the optimized mesh"
"$MT" score "$out/fillet-default.msh" --size 0.1 --json >"$tmp/default.json" ||
    fail "meshtune score cannot read the default mesh"
python3 - "$tmp/best.json" "$tmp/default.json" "$tmp/fillet1.out" <<'PY' || fail "fillet result"
import json, re, sys
best, default = (json.load(open(p)) for p in sys.argv[1:3])
text = open(sys.argv[3]).read()
assert best["triangles"] == 0 and best["quads"] > 0, "optimized mesh not all quads: %r" % best
assert best["total"] < default["total"], (best["total"], default["total"])
m = re.search(r"^total score\s+(\S+)\s+(\S+)", text, re.M)
assert m, "no 'total score' row in the result table"
job_default, job_best = float(m.group(1)), float(m.group(2))
assert job_best < 0.75 * job_default, (job_default, job_best)
PY
cmp -s "$tmp/fillet1/fillet-best.msh" "$tmp/fillet2/fillet-best.msh" ||
    fail "two fresh daemons gave different best meshes for the same job"

DEMO_DIR="$tmp/blade" && mkdir -p "$DEMO_DIR" && export DEMO_DIR
"$root/scripts/demo-blade" >"$tmp/blade.out" 2>&1 ||
    { tail -n 30 "$tmp/blade.out" >&2; fail "scripts/demo-blade failed"; }
for f in fanblade-best.msh fanblade-areas.svg; do
    [ -s "$DEMO_DIR/$f" ] || fail "scripts/demo-blade announced $f but did not write it"
done
svg_ok "$DEMO_DIR/fanblade-areas.svg" || fail "fanblade-areas.svg is not a well-formed SVG picture"
"$MT" score "$DEMO_DIR/fanblade-best.msh" --size 0.3 --json >"$tmp/blade.json" ||
    fail "meshtune score cannot read the assembled blade mesh"
python3 - "$tmp/blade.json" <<'PY' || fail "blade mesh"
import json, sys
r = json.load(open(sys.argv[1]))
assert r["elements"] > 1000 and r["inverted"] == 0, r
assert r["quads"] > 0.9 * r["elements"], "mostly triangles: %r" % r
PY
echo "demo_test: both main jobs ran and wrote what they announce"
