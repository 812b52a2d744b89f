#!/usr/bin/env bash
# `meshtune score` as a user runs it: the real gmsh binary writes one quad mesh in all four MSH
# flavours, and every flavour must score identically; bad input must give exit status 2 and a
# message that names the file and the position.
set -u
BUILD=${BUILD:-build}
MT="$BUILD/meshtune"
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fail() { echo "score_cli: $*" >&2; exit 1; }

cat >"$tmp/plate.geo" <<'GEO'
SetFactory("OpenCASCADE");
Rectangle(1) = {0, 0, 0, 2, 1};
Disk(2) = {1.2, 0.5, 0, 0.25};
BooleanDifference{ Surface{1}; Delete; }{ Surface{2}; Delete; }
Mesh.MeshSizeMax = 0.12;
Mesh.RecombineAll = 1;
Mesh.Algorithm = 6;
GEO
for f in msh22 msh41; do
    for b in "" -bin; do
        gmsh -2 "$tmp/plate.geo" -format $f $b -o "$tmp/plate-$f$b.msh" -v 0 >/dev/null 2>&1 ||
            fail "gmsh could not write $f$b"
    done
done
# The ASCII 4.1 file is the reference: every flavour must give the same report.
"$MT" score "$tmp/plate-msh41.msh" --size 0.12 --max-edge 0.15 --json >"$tmp/ref.json" ||
    fail "score of the ASCII 4.1 mesh failed"
grep -q '"total"' "$tmp/ref.json" || fail "no total in --json output"
python3 - "$tmp/ref.json" <<'PY' || fail "reference report is not plausible"
import json, sys
r = json.load(open(sys.argv[1]))
assert r["elements"] > 50 and r["quads"] > 0, r
assert r["inverted"] == 0, r
assert abs(r["area"] - (2 - 3.141592653589793 * 0.25**2)) < 0.01, r["area"]
assert r["element_count"] is not None and r["oversize"] is not None
t = 3*r["pattern"] + 2*r["element_quality"] + r["element_count"] + 3*r["triangle"] + 10*r["oversize"] + 10*r["invalid"] + 3*(r["resolution"] or 0)
assert abs(t - r["total"]) < 1e-9, (t, r["total"])
PY
for f in msh22 msh22-bin msh41-bin; do
    "$MT" score "$tmp/plate-$f.msh" --size 0.12 --max-edge 0.15 --json >"$tmp/$f.json" ||
        fail "score of $f failed"
    python3 - "$tmp/ref.json" "$tmp/$f.json" <<'PY' || fail "$f scores differently from ASCII 4.1"
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
def close(x, y):
    if isinstance(x, dict): return all(close(x[k], y[k]) for k in x)
    if isinstance(x, list): return len(x) == len(y) and all(close(p, q) for p, q in zip(x, y))
    if isinstance(x, str): return x == y
    if x is None or y is None: return x is y
    return abs(x - y) <= 1e-9 * max(1, abs(x))
assert close(a, b), (a, b)
PY
done

# --size alone limits edges to 1.5 S, as a job does; --no-max-edge turns it off; the hole (one
# closed curve) is the only curved curve, its spans estimated from the file.
"$MT" score "$tmp/plate-msh41.msh" --size 0.12 --json >"$tmp/def.json" || fail "--size alone"
"$MT" score "$tmp/plate-msh41.msh" --size 0.12 --max-edge 0.18 --json >"$tmp/l18.json" ||
    fail "--max-edge 0.18"
"$MT" score "$tmp/plate-msh41.msh" --size 0.12 --no-max-edge --json >"$tmp/off.json" ||
    fail "--no-max-edge"
python3 - "$tmp/def.json" "$tmp/l18.json" "$tmp/off.json" <<'PY' || fail "edge limit default or curves wrong"
import json, sys
d, l, o = (json.load(open(p)) for p in sys.argv[1:4])
assert d["oversize"] == l["oversize"] and d["total"] == l["total"], (d, l)
assert o["oversize"] is None, o
c = d["curves"]
assert c["curves"] == 1 and c["exact"] == 0 and c["edges"] >= 6, c
assert abs(c["span_max"] - 360.0 / c["edges"]) < 0.5 * 360.0 / c["edges"], c
assert d["resolution"] == c["over"] / c["edges"], d
PY
"$MT" score "$tmp/plate-msh41.msh" --size 0.1 --max-edge 0.2 --no-max-edge 2>"$tmp/err" >/dev/null
[ $? -eq 1 ] || fail "--max-edge with --no-max-edge should exit 1"
"$MT" score "$tmp/plate-msh41.msh" --max-span-deg 22.4 2>"$tmp/err" >/dev/null
[ $? -eq 1 ] && grep -q 'max_span_deg' "$tmp/err" || fail "bad --max-span-deg: $(cat "$tmp/err")"

# The table form without --size says the element count term is left out.
out=$("$MT" score "$tmp/plate-msh41.msh") || fail "table output failed"
grep -q 'left out of the total' <<<"$out" || fail "table does not say the count term is left out"

# Bad input: exit 2, message on stderr naming the file.
printf '$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\n1 2 1 2\n' >"$tmp/cut.msh"
"$MT" score "$tmp/cut.msh" 2>"$tmp/err" >/dev/null; rc=$?
[ "$rc" -eq 2 ] || fail "truncated file: exit $rc, expected 2"
grep -q 'cut.msh' "$tmp/err" || fail "truncated file: message does not name the file: $(cat "$tmp/err")"
"$MT" score "$tmp/does-not-exist.msh" 2>"$tmp/err" >/dev/null; rc=$?
[ "$rc" -eq 2 ] || fail "missing file: exit $rc, expected 2"
"$MT" score "$tmp/plate-msh41.msh" --weights pattern=-1 2>"$tmp/err" >/dev/null; rc=$?
[ "$rc" -eq 1 ] || fail "negative weight: exit $rc, expected 1"
grep -q 'weights.pattern' "$tmp/err" || fail "negative weight: message does not name it: $(cat "$tmp/err")"
"$MT" score 2>/dev/null; [ $? -eq 1 ] || fail "no arguments should exit 1"
# Regional metrics from a settings file: a 3-layer strip between two physical curves.
gmsh -2 tests/data/strip_regions.geo -o "$tmp/strip.msh" -v 0 >/dev/null 2>&1 || fail "gmsh: strip"
for k in 3 2; do
    printf '{"size": 0.1, "regions": [{"kind": "thickness", "between": ["blade_left", "blade_right"], "layers": %d, "weight": 2}]}\n' "$k" >"$tmp/m$k.json"
    "$MT" score "$tmp/strip.msh" --metric "$tmp/m$k.json" --json >"$tmp/r$k.json" ||
        fail "score --metric (layers $k) failed"
done
python3 - "$tmp/r3.json" "$tmp/r2.json" <<'PY' || fail "regional thickness term is wrong"
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
assert a["regions"][0]["value"] == 0, a["regions"]       # 3 layers everywhere, as asked
assert b["regions"][0]["value"] == 1, b["regions"]       # never the 2 asked for
assert abs(b["total"] - a["total"] - 2.0) < 1e-9, (a["total"], b["total"])  # weight 2
PY
printf '{"regions": [{"kind": "pattern", "region": "no_such_surface", "weight": 1}]}\n' >"$tmp/bad.json"
"$MT" score "$tmp/strip.msh" --metric "$tmp/bad.json" 2>"$tmp/err" >/dev/null; rc=$?
[ "$rc" -eq 2 ] || fail "unknown region: exit $rc, expected 2"
grep -q 'no_such_surface' "$tmp/err" || fail "unknown region not named: $(cat "$tmp/err")"
printf '{"regions": [{"kind": "thickness"}]}\n' >"$tmp/bad2.json"
"$MT" score "$tmp/strip.msh" --metric "$tmp/bad2.json" 2>"$tmp/err" >/dev/null; rc=$?
[ "$rc" -eq 1 ] || fail "bad region settings: exit $rc, expected 1"
grep -q 'regions\[0\]' "$tmp/err" || fail "bad region settings not named: $(cat "$tmp/err")"
echo "score_cli: ok"
