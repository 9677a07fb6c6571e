#!/usr/bin/env bash
# The command-line contract (INTERFACE.md): results on good input, and on bad input exit status 2,
# one line on stderr naming the file and the problem, and no output file written.
# usage: cli_test.sh PATH/TO/ffit DATA_DIR
set -u
ffit=$1
data=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
passed=0
failed=0

fail() { echo "FAIL: $*"; failed=$((failed + 1)); }
pass() { passed=$((passed + 1)); }
# FFIT_CLI_QUICK=1 (CI's sanitizer build, thirty times slower) leaves out the runs that repeat a
# fit for another answer to compare (threads, coordinates far off, duplicated points, Ctrl-C at
# six moments) and the long runs whose code a shorter one here or in ffit_tests takes too (the
# forward objective on the peak, a ridge refused on the aorta, two of the three seeds of flat
# plates); a report onto a full stdout is a flat plate's there.
# Every command is still run; Release runs them all.
full() { [ -z "${FFIT_CLI_QUICK:-}" ]; }

# expect_error NAME SUBSTRING ARGS...: exit 2, one stderr line containing SUBSTRING, no report file.
expect_error() {
  local name=$1 substring=$2
  shift 2
  rm -f "$work/out.json"
  "$ffit" "$@" --json "$work/out.json" >"$work/stdout" 2>"$work/stderr"
  local status=$?
  local lines
  lines=$(wc -l <"$work/stderr")
  if [ "$status" -ne 2 ]; then fail "$name: exit status $status, expected 2"; return; fi
  if [ "$lines" -ne 1 ]; then fail "$name: $lines lines on stderr, expected 1: $(cat "$work/stderr")"; return; fi
  if ! grep -qF -- "$substring" "$work/stderr"; then fail "$name: stderr lacks '$substring': $(cat "$work/stderr")"; return; fi
  if [ -e "$work/out.json" ]; then fail "$name: wrote an output file"; return; fi
  if [ -s "$work/stdout" ]; then fail "$name: printed on stdout"; return; fi
  pass
}

# A report holds every key INTERFACE.md lists, with finite numbers.
expect_keys() {
  local name=$1 file=$2
  shift 2
  for key in "$@"; do
    if ! grep -Eq "\"$key\": -?[0-9]" "$file"; then fail "$name: no numeric \"$key\" in $(cat "$file")"; return; fi
  done
  pass
}

good="$data/cgal/knot.off"
printf '0 0 0\n1 0 0\n0 1 0\n' >"$work/three.xyz"

# --- good input ---------------------------------------------------------------------------------
"$ffit" distance "$good" "$data/cgal/knot.off" --json "$work/self.json" 2>"$work/stderr"
[ $? -eq 0 ] && pass || fail "distance of a mesh to itself failed: $(cat "$work/stderr")"
expect_keys "self distance" "$work/self.json" mdhd_ab mdhd_ba hausdorff sigma_ab
grep -Eq '"mdhd_ab": 0(\.0+)?(e[-+0-9]+)?,' "$work/self.json" && pass || fail "M(knot, knot) is not 0: $(grep mdhd_ab "$work/self.json")"
"$ffit" distance "$data/pcl/lamppost.xyz" "$data/vmtk/aorta-surface.stl" >"$work/stdout.json" 2>"$work/stderr"
[ $? -eq 0 ] && pass || fail "distance to stdout failed"
expect_keys "stdout report" "$work/stdout.json" mdhd_ab mdhd_ba hausdorff sigma_ab
[ -s "$work/stderr" ] && fail "a successful run printed on stderr: $(cat "$work/stderr")" || pass
"$ffit" distance "$good" "$work/three.xyz" --roi "sphere:0,0,0,10" --json "$work/roi.json" 2>/dev/null
[ $? -eq 0 ] && pass || fail "distance with an ROI that selects everything failed"

# the README's main job: a real scan with a known answer (CGAL's cube.pwn, points with normals,
# read as .xyz): a step of -0.0513 from z 0.3718 to 0.3205 at y 0.2563 along x
"$ffit" recognize "$data/cgal/cube.pwn" --roi box:-0.12,0.21,0.25,0.12,0.31,0.45 --json "$work/main.json" 2>"$work/stderr"
[ $? -eq 0 ] && grep -q "^recognized: step$" "$work/stderr" && grep -Eq "^margin: [0-9.]* ahead of (none|[a-z]+, [0-9.]* of none) \(BIC\)$" "$work/stderr" \
  && ! grep -q "^warning" "$work/stderr" && pass || fail "the main job: $(cat "$work/stderr")"
python3 - "$work/main.json" <<'PY' && pass || fail "the main job's step is not the cube's edge"
import json, sys
r = json.load(open(sys.argv[1]))
assert r["type"] == "step" and r["region"]["points"] == 382, (r["type"], r["region"])
p = [c for c in r["candidates"] if c["template"] == "step"][0]["params"]
lower, upper = sorted([p["center"][2], p["center"][2] + p["height"] * p["normal"][2]])
assert abs(lower - 0.3205) < 0.0005 and abs(upper - 0.3718) < 0.0005, (lower, upper)
assert abs(p["center"][1] - 0.2563) < 0.001 and abs(p["axis"][0]) > 0.9995 and abs(p["normal"][2]) > 0.9995, p
PY
# its base (the cube's flat top) and the base alone, in INTERFACE.md's form; --base plane gives the same step
python3 - "$work/main.json" <<'PY' && pass || fail "the main job's base is not reported as a plane, or none_base is missing"
import json, sys
r = json.load(open(sys.argv[1]))
step = [c for c in r["candidates"] if c["template"] == "step"][0]
assert step["base"]["type"] == "plane" and "base_k1" not in step["params"], step["base"]
assert r["none_base"]["type"] in ("plane", "cylinder", "sphere", "quadric") and len(r["none_base"]["normal"]) == 3, r["none_base"]
s = r["region"]["sampling"]  # a point set: its points, and the distances to them
assert s["method"] == "points" and s["distances_to"] == "points" and s["surface_faces"] == 0, s
PY
"$ffit" recognize "$data/cgal/cube.pwn" --roi box:-0.12,0.21,0.25,0.12,0.31,0.45 --base plane --json "$work/main-plane.json" 2>/dev/null
python3 -c "
import json, sys
a, b = [[c for c in json.load(open(f))['candidates'] if c['template'] == 'step'][0]['params'] for f in ('$work/main.json', '$work/main-plane.json')]
sys.exit(0 if abs(a['height'] - b['height']) < 1e-9 and json.load(open('$work/main-plane.json'))['none_base']['type'] == 'plane' else 1)" \
  && pass || fail "--base plane changes the main job's step, or its none_base is not the plane"
# a bump on a curved panel (a cylinder of radius 25, the bump 1.5 high on it, noise 0.02):
# fitted on a cylinder, its base in the report; deform reads the base back and raises the bump on it
python3 - "$work/panel.xyz" <<'PY'
import math, random, sys
random.seed(1)
R = 25.0
phi = lambda t: (1 - t * t) ** 3 if t < 1 else 0.0
with open(sys.argv[1], "w") as f:
    for i in range(8000):
        x, y = random.uniform(-8, 8), random.uniform(-8, 8)
        z = -(R - math.sqrt(R * R - x * x)) + 1.5 * phi(math.hypot((x - 1) / 3.0, (y + 0.5) / 2.2)) + random.gauss(0, 0.02)
        f.write("%.6f %.6f %.6f\n" % (x, y + 3, z + 5))
PY
"$ffit" fit "$work/panel.xyz" --template bump --json "$work/panel.json" 2>"$work/stderr"
python3 - "$work/panel.json" <<'PY' && pass || fail "the bump on a panel is not fitted on its cylinder: $(cat "$work/stderr")"
import json, sys
r = json.load(open(sys.argv[1]))
b, p = r["base"], r["params"]
assert r["found"] and b["type"] == "cylinder" and abs(b["radius"] / 25 - 1) < 0.01 and abs(abs(b["cylinder_axis"][1]) - 1) < 1e-3, b
assert abs(p["height"] / 1.5 - 1) < 0.02 and abs(p["radius_u"] / 3 - 1) < 0.02 and abs(p["radius_v"] / 2.2 - 1) < 0.02, p
assert "base_k1" in p and "base_k1" in r["standard_errors"], p
PY
"$ffit" deform "$work/panel.xyz" --fit "$work/panel.json" --scale height=1.8 --out "$work/panel-18.xyz" 2>/dev/null && pass || fail "deform does not read a fit on a curved base"
if full; then
  "$ffit" fit "$work/panel-18.xyz" --template bump --json "$work/panel-18.json" 2>/dev/null
  python3 - "$work/panel.json" "$work/panel-18.json" <<'PY' && pass || fail "the bump raised 1.8 times on its panel is not 1.8 times as high on the same cylinder"
import json, sys
a, b = (json.load(open(f)) for f in sys.argv[1:])
assert abs(b["params"]["height"] / (1.8 * a["params"]["height"]) - 1) < 0.01, (a["params"]["height"], b["params"]["height"])
assert b["base"]["type"] == "cylinder" and abs(b["base"]["radius"] / a["base"]["radius"] - 1) < 0.005, b["base"]
PY
fi
cp "$data/cgal/cube.pwn" "$work/cube.PWN"
"$ffit" recognize "$work/cube.PWN" --roi box:-0.12,0.21,0.25,0.12,0.31,0.45 --json "$work/main-upper.json" 2>/dev/null
cmp -s <(grep -v 'time_s\|"file"' "$work/main.json") <(grep -v 'time_s\|"file"' "$work/main-upper.json") && pass || fail "a .PWN reads otherwise than a .pwn"

# fit and recognize on a real scan: a peak of CGAL's three_peaks
peak="$data/cgal/three_peaks.off"
roi="sphere:-4.5,6,13,5.5"
"$ffit" recognize "$peak" --roi "$roi" --json "$work/rec.json" 2>"$work/stderr"
[ $? -eq 0 ] && pass || fail "recognize failed: $(cat "$work/stderr")"
grep -q '"type": "bump"' "$work/rec.json" && pass || fail "the peak is not recognized as a bump: $(grep '"type"' "$work/rec.json" | tail -1)"
grep -q "recognized: bump" "$work/stderr" && pass || fail "recognize does not print the recognized type"
[ "$(grep -c '"template":' "$work/rec.json")" -eq 4 ] && pass || fail "recognize does not report a candidate for each of bump, ridge, hole and step"
# the peak's bump runs to the ends of its maps (the sphere holds only its top): the
# report and stderr say so; margins, standard errors and the base are in the report
grep -q "^warning: at_bound: height" "$work/stderr" && pass || fail "recognize does not print the bump's at_bound warning on stderr"
python3 - "$work/rec.json" <<'PY' && pass || fail "the recognize report lacks margin, ambiguous, standard_errors, warnings or base"
import json, sys
r = json.load(open(sys.argv[1]))
assert r["ambiguous"] is False and r["margin"]["none"] > 10 and r["margin"]["runner_up"] > 6, r["margin"]
for c in r["candidates"]:
    assert set(c["standard_errors"]) >= {"center", "normal", "axis"} | (set(c["params"]) - {"center", "normal", "axis"}), c["standard_errors"]
    assert c["base"]["type"] == "plane" and isinstance(c["warnings"], list)
    assert all(set(w) == {"code", "message"} for w in c["warnings"])
bump = r["candidates"][0]
assert {w["code"] for w in bump["warnings"]} >= {"at_bound"}, bump["warnings"]
PY
# the same answer on 1 and 2 threads: the JSON byte for byte but for the times
if full; then
  for t in 1 2; do "$ffit" recognize "$peak" --roi "$roi" --threads $t --json "$work/rec$t.json" 2>/dev/null; done
  cmp -s <(grep -v time_s "$work/rec1.json") <(grep -v time_s "$work/rec2.json") && pass || fail "recognize answers differently on 1 and 2 threads"
fi
expect_error "negative thread count" "--threads" recognize "$peak" --roi "$roi" --threads -1
"$ffit" fit "$peak" --roi "$roi" --template bump --json "$work/fit.json" --mesh "$work/fit.ply" --distances "$work/dist.ply" 2>"$work/stderr"
[ $? -eq 0 ] && pass || fail "fit failed: $(cat "$work/stderr")"
expect_keys "fit report" "$work/fit.json" objective sigma mdhd iterations time_s height radius_u radius_v
grep -q '"converged": true' "$work/fit.json" && pass || fail "the fit did not converge"
for key in center normal axis; do grep -q "\"$key\": \[" "$work/fit.json" && pass || fail "fit report lacks $key"; done
# a mesh's region: sampled by area, its distances to its surface cut to the ROI
python3 - "$work/fit.json" <<'PY' && pass || fail "the mesh region's sampling: $(grep -A12 '"sampling"' "$work/fit.json")"
import json, sys
s = json.load(open(sys.argv[1]))["region"]["sampling"]
assert s["distances_to"] == "surface" and s["surface_faces"] > 0 and 0 < s["surface_area"] <= s["area"], s
PY
head -c 400 "$work/dist.ply" | grep -q "property double distance" && pass || fail "--distances has no distance property"
head -c 400 "$work/fit.ply" | grep -q "element face" && pass || fail "--mesh wrote no mesh"
# (quick: the forward fits of a bump plate below say the same)
if full; then
  "$ffit" fit "$peak" --roi "$roi" --template bump --direction forward --json "$work/forward.json" 2>/dev/null
  [ $? -le 1 ] && grep -q '"direction": "forward"' "$work/forward.json" && pass || fail "the paper's forward objective is not selectable"
fi
# a type that is not there: the fit runs, says so (found: false, status no_feature) and exits 1.
# (A ridge over this peak beats the flat base by BIC, as any curved sheet would: it
# is found, with its footprint outside the data, and recognition takes the bump; a hole is not.)
"$ffit" fit "$peak" --roi "$roi" --template hole --json "$work/nohole.json" 2>"$work/stderr"
status=$?
[ $status -eq 1 ] && grep -q '"found": false' "$work/nohole.json" && grep -q '"status": "no_feature"' "$work/nohole.json" \
  && grep -q "no such feature: no hole in the region" "$work/stderr" && [ "$(wc -l <"$work/stderr")" -eq 1 ] \
  && pass || fail "a hole fitted to a bump: status $status, $(cat "$work/stderr")"

# --- bad input ----------------------------------------------------------------------------------
expect_error "missing file" "$work/missing.xyz: no such file" distance "$work/missing.xyz" "$good"
expect_error "missing second file" "$work/nope.off: no such file" distance "$good" "$work/nope.off"
printf '0 0 0\n' >"$work/a.txt"
expect_error "unknown ending" "$work/a.txt: unknown file ending" distance "$work/a.txt" "$good"
: >"$work/empty.xyz"
expect_error "empty file" "$work/empty.xyz: file is empty" distance "$work/empty.xyz" "$good"
printf 'ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\nproperty float z\nend_header\n' >"$work/header.ply"
expect_error "header with no points" "$work/header.ply: holds no points" distance "$work/header.ply" "$good"
printf '0 0 0\nnan 1 2\n' >"$work/nan.xyz"
expect_error "NaN coordinate" "$work/nan.xyz: line 2 has a non-finite number" distance "$work/nan.xyz" "$good"
printf '0 0 0\n1 2 inf\n' >"$work/inf.xyz"
expect_error "Inf coordinate" "$work/inf.xyz: line 2 has a non-finite number" distance "$good" "$work/inf.xyz"
printf '0 0 0\n1 2 x3\n' >"$work/bad.xyz"
expect_error "malformed line" "$work/bad.xyz: line 2 is malformed" distance "$work/bad.xyz" "$good"
printf 'OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n' >"$work/quad.off"
expect_error "non-triangle face" "$work/quad.off: face 0 has 4 vertices" distance "$work/quad.off" "$good"
expect_error "ROI with too few points" "$good: the region of interest selects 0 points" distance "$good" "$good" --roi "sphere:100,100,100,1"
expect_error "malformed ROI" "--roi 'sphere:1,2': a sphere takes 4 numbers" distance "$good" "$good" --roi "sphere:1,2"
expect_error "a folder" "$work: is a directory" distance "$work" "$good"
expect_error "missing operand" "no B given (usage: ffit distance A B" distance "$good"
expect_error "unknown flag" "unrecognised option '--frobnicate'" distance "$good" "$good" --frobnicate

expect_error "unknown template" "unknown template 'blob'" fit "$good" --template blob
# the distance engine: a name it does not know, and Embree where it was not built
expect_error "unknown engine" "unknown engine 'optix' (expected cgal or embree)" distance "$good" "$good" --engine optix
expect_error "unknown engine on fit" "unknown engine 'optix'" fit "$good" --template bump --engine optix
if "$ffit" distance "$good" "$good" --engine embree >/dev/null 2>"$work/stderr"; then
  # built with Embree: the same numbers as CGAL's
  "$ffit" distance "$good" "$good" --engine cgal --json "$work/dc.json" 2>/dev/null
  "$ffit" distance "$good" "$good" --engine embree --json "$work/de.json" 2>/dev/null
  python3 -c "
import json, sys
a, b = json.load(open('$work/dc.json')), json.load(open('$work/de.json'))
sys.exit(0 if all(abs(a[k] - b[k]) <= 1e-9 * max(1, abs(a[k])) for k in ('mdhd_ab', 'mdhd_ba', 'hausdorff')) else 1)" \
    && pass || fail "distance answers differently on Embree"
else
  expect_error "embree not built" "--engine embree: the distance engine 'embree' is not built into this ffit" recognize "$good" --engine embree
fi
expect_error "tube is not fitted by fit" "tubes are fitted by 'ffit extend'" fit "$good" --template tube
expect_error "unknown type in --types" "unknown template 'cone'" recognize "$good" --types bump,cone
expect_error "unknown direction" "unknown objective direction 'sideways'" fit "$good" --template bump --direction sideways
expect_error "unknown base" "--base must be auto, plane, cylinder, sphere or quadric, not 'torus'" recognize "$good" --base torus
expect_error "too few points to fit" "$work/three.xyz: the region holds 3 points; at least 10" fit "$work/three.xyz" --template bump
expect_error "ROI selects too few to recognize" "$good: the region of interest selects 0 points" recognize "$good" --roi "box:5,5,5,6,6,6"
for i in $(seq 1 20); do echo "$i $((2 * i)) $((3 * i))"; done >"$work/line.xyz"
expect_error "collinear region" "$work/line.xyz: the region's points are collinear" recognize "$work/line.xyz"
for i in $(seq 1 20); do echo "1 2 3"; done >"$work/same.xyz"
expect_error "identical points" "$work/same.xyz: all points of the region are identical" fit "$work/same.xyz" --template bump
# Every point three times over: a flat grid is still a flat grid.
for i in $(seq 0 9); do for j in $(seq 0 9); do for k in 1 2 3; do echo "$i $j 0"; done; done; done >"$work/dup.xyz"
"$ffit" recognize "$work/dup.xyz" --json "$work/dup.json" 2>/dev/null
[ $? -eq 0 ] && grep -q '"type": "none"' "$work/dup.json" && pass || fail "a duplicated flat grid is not recognized as none"
rm -f "$work/never.ply"
"$ffit" fit "$work/missing.xyz" --template bump --mesh "$work/never.ply" >/dev/null 2>&1
[ ! -e "$work/never.ply" ] && pass || fail "a failing fit wrote its --mesh file"

# An existing report is not overwritten by a failing run.
echo keep >"$work/keep.json"
"$ffit" distance "$work/missing.xyz" "$good" --json "$work/keep.json" 2>/dev/null
[ "$(cat "$work/keep.json")" = keep ] && pass || fail "a failing run overwrote an existing report"

# extend on real data: vmtk's aorta (open ends) tracked from a point in each iliac branch up
# through the bifurcation to the inlet and down to the branch's outlet; checked against vmtk's own
# centerline of that branch (line 0 or 1) and its maximum inscribed sphere radii (Voronoi-based,
# another method entirely).
aorta="$data/vmtk/aorta-surface.stl"
# vmtk's lines by their id, each point (x, y, z, inscribed radius), and a point's foot on one
cat >"$work/vmtk.py" <<'PY'
import csv, math
def lines_of(path):
    lines = {}
    for q in csv.DictReader(open(path)):
        lines.setdefault(q["line_id"], []).append((float(q["x"]), float(q["y"]), float(q["z"]), float(q["max_inscribed_sphere_radius"])))
    return lines
def length(line):
    return sum(math.dist(line[i][:3], line[i + 1][:3]) for i in range(len(line) - 1))
def project(line, c):  # (distance, arc, reference radius) of c's foot on the line
    best, arc = (1e9, 0, 0), 0
    for a, b in zip(line, line[1:]):
        ab = [b[k] - a[k] for k in range(3)]
        L = math.sqrt(sum(x * x for x in ab))
        if L == 0:
            continue
        t = max(0, min(1, sum((c[k] - a[k]) * ab[k] for k in range(3)) / (L * L)))
        d = math.dist([a[k] + t * ab[k] for k in range(3)], c)
        if d < best[0]:
            best = (d, arc + t * L, a[3] + t * (b[3] - a[3]))
        arc += L
    return best
PY
for branch in "0 229.0,123.5,24.5" "1 214.3,120.3,27.4"; do
set -- $branch
"$ffit" extend "$data/vmtk/aorta-surface-open-ends.stl" --template tube --start "$2" --json "$work/aorta.json" \
  --steps-csv "$work/aorta.csv" --mesh "$work/aorta.ply" 2>"$work/aorta.err"
[ $? -eq 0 ] && pass || fail "extend on the aorta (branch $1) did not succeed: $(tail -1 "$work/aorta.err")"
python3 - "$work/aorta.json" "$work/aorta.csv" "$data/vmtk/aorta-centerline-radius.csv" "$1" "$work" <<'PY' && pass || fail "the aorta's track (branch $1) is off vmtk's centerline or radii"
import json, math, sys
sys.path.insert(0, sys.argv[5])
from vmtk import lines_of, length, project
r = json.load(open(sys.argv[1]))
steps = r["steps"]
assert r["template"] == "tube" and r["estimator"] == "bspline", r
assert r["stopped_because"] == "left_region" and r["stopped_back"] == "left_region", (r["stopped_because"], r["stopped_back"])
assert all(set(s) >= {"index", "center", "axis", "radius", "objective", "time_s"} for s in steps)
assert [s["index"] for s in steps] == list(range(len(steps)))
lines = open(sys.argv[2]).read().splitlines()
assert lines[0].startswith("index,x,y,z") and len(lines) == len(steps) + 1
# vmtk's line runs from the inlet to this branch's outlet
line = lines_of(sys.argv[3])[sys.argv[4]]
total = length(line)
feet = [project(line, s["center"]) for s in steps]
span = max(f[1] for f in feet) - min(f[1] for f in feet)
assert span > 0.9 * total, (span, total)  # end to end
print("aorta, branch %s: %d steps over %.1f of vmtk's %.1f mm; radius / inscribed radius:" % (sys.argv[4], len(steps), span, total))
ratios = []
for s, (d, arc, ref) in zip(steps, feet):
    if 2 < arc < total - 2:  # the centerline's own ends stop short of the vessel's
        ratios.append(s["radius"] / ref)
        print("  arc %5.1f mm: radius %.2f, vmtk %.2f (x%.3f), %.2f mm off its centerline" % (arc, s["radius"], ref, s["radius"] / ref, d))
        assert d < 0.3 * ref, (arc, d, ref)
        assert 0.95 < s["radius"] / ref < 1.15, (arc, s["radius"], ref)
ratios.sort()
print("  median ratio %.3f over %d interior steps" % (ratios[len(ratios) // 2], len(ratios)))
PY
done
grep -q "^step 1/" "$work/aorta.err" && pass || fail "extend shows no step counter on stderr"
# the whole tree: from a start in the trunk, and from one in each iliac artery, the
# branches together cover both of vmtk's lines (inlet to each outlet) within 0.3 r of them, their
# radii 0.95-1.15 of vmtk's, away from vmtk's bifurcation (1.5 of the largest radius there,
# where the wall is no tube's) and the lines' ends; the junction reported lies at vmtk's
# bifurcation (within 3 of its inscribed radii); --no-branches gives the single track
for start in 221.9,165,22 229.0,123.5,24.5 214.3,120.3,27.4; do
rm -f "$work/tree.ply"
"$ffit" extend "$data/vmtk/aorta-surface-open-ends.stl" --template tube --start "$start" --json "$work/tree.json" --mesh "$work/tree.ply" 2>/dev/null
[ $? -eq 0 ] && [ -s "$work/tree.ply" ] && pass || fail "extend on the aorta's tree (start $start) did not succeed or wrote no swept surface"
python3 - "$work/tree.json" "$data/vmtk/aorta-centerline-radius.csv" "$start" "$work" <<'PY' && pass || fail "the aorta's tree (start $start) is off vmtk's centerlines or radii"
import json, math, sys
sys.path.insert(0, sys.argv[4])
from vmtk import lines_of, length, project
r = json.load(open(sys.argv[1]))
branches, junctions = r["branches"], r["junctions"]
assert branches[0]["parent"] is None and all(b["parent"] in range(len(branches)) for b in branches[1:]), branches
assert [b["id"] for b in branches] == list(range(len(branches)))
assert branches[0]["steps"] == r["steps"] and r["branch_limit"] is False
# the report's own stops keep INTERFACE.md's words; a branch's may be `junction`
assert {r["stopped_because"], r["stopped_back"]} <= {"gate", "left_region", "max_steps", "closed_loop"}, r["stopped_because"]
assert any(b["stopped_inward"] == "junction" for b in branches[1:])
assert all(set(b) >= {"id", "parent", "steps", "stopped_because", "stopped_inward"} for b in branches)
# one bifurcation (the branch that runs through it and the one that leaves it, or the trunk's end and both)
assert len(junctions) == 1 and len(junctions[0]["branches"]) >= 2, junctions
lines = lines_of(sys.argv[2])
# vmtk's bifurcation: where its two lines part (1 mm apart), with its inscribed radius there
split = next(p for p, q in zip(lines["0"], lines["1"]) if math.dist(p[:3], q[:3]) > 1)
assert math.dist(split[:3], junctions[0]["center"]) < 3 * split[3], (split, junctions)
steps = [s for b in branches for s in b["steps"]]
zone = 1.5 * max(s["radius"] for s in steps if math.dist(s["center"], split[:3]) < 2 * split[3])
for lid, line in lines.items():
    total = length(line)
    feet = []
    for s in steps:
        d, arc, ref = project(line, s["center"])
        if d < min(project(l2, s["center"])[0] for k, l2 in lines.items() if k != lid) or d < 0.3 * ref:
            feet.append((arc, d, ref, s))
    arcs = sorted(f[0] for f in feet)
    gaps = [b - a for a, b in zip(arcs, arcs[1:])]
    print("aorta tree from %s, line %s: %d branches, %d steps over %.1f of %.1f mm, largest gap %.1f mm" % (sys.argv[3], lid, len(branches), len(feet), arcs[-1] - arcs[0], total, max(gaps)))
    assert arcs[-1] - arcs[0] > 0.9 * total and max(gaps) < 0.2 * total, (arcs, total)
    for arc, d, ref, s in feet:
        if 2 < arc < total - 2 and math.dist(s["center"], split[:3]) > zone:
            assert d < 0.3 * ref and 0.95 < s["radius"] / ref < 1.15, (lid, arc, d, ref, s["radius"])
PY
done
"$ffit" extend "$data/vmtk/aorta-surface-open-ends.stl" --template tube --start 221.9,165,22 --no-branches --json "$work/tree.json" 2>/dev/null
python3 -c "import json, sys; r = json.load(open(sys.argv[1])); assert 'branches' not in r and r['stopped_back'] == 'gate', r['stopped_back']" "$work/tree.json" \
  && pass || fail "extend --no-branches from the aorta's trunk did not stop at the bifurcation alone"
[ -s "$work/aorta.ply" ] && pass || fail "extend --mesh wrote no swept surface"
expect_error "extend: a start off the data" "not on or inside a tube" extend "$aorta" --template tube --start 0,0,0
expect_error "extend: a malformed start" "--start '1,2': expected X,Y,Z" extend "$aorta" --template tube --start 1,2
# (quick: the ridge asked of a cylinder below is refused with the same words)
full && expect_error "extend: no ridge at the start" "no ridge fits the data near the start point" extend "$aorta" --template ridge --start 218.5,150,25
# a plot of the steps: an SVG document with a polyline per panel
"$ffit" extend "$aorta" --template tube --start 218.5,150.0,25.0 --plot "$work/aorta.svg" --json "$work/plot.json" 2>/dev/null
python3 - "$work/aorta.svg" <<'PY' && pass || fail "extend --plot wrote no SVG with two curves"
import sys, xml.etree.ElementTree as ET
root = ET.parse(sys.argv[1]).getroot()
assert root.tag.endswith("svg") and len(root.findall("{http://www.w3.org/2000/svg}polyline")) == 2
PY

# extend --template ridge on a scan of a ridge along an arc of radius 10 (h 0.5, w 1), made here
python3 - "$work/arc-ridge.off" <<'PY'
import math, sys
nx, ny = 181, 101
with open(sys.argv[1], "w") as f:
    f.write("OFF\n%d %d 0\n" % (nx * ny, 2 * (nx - 1) * (ny - 1)))
    for j in range(ny):
        for i in range(nx):
            x, y = -9 + 18 * i / (nx - 1), 2 + 10 * j / (ny - 1)
            t = abs(math.hypot(x, y) - 10)
            f.write("%.6f %.6f %.6f\n" % (x, y, 0.5 * (1 - t * t) ** 3 if t < 1 else 0))
    for j in range(ny - 1):
        for i in range(nx - 1):
            a, b, c, d = j * nx + i, j * nx + i + 1, (j + 1) * nx + i + 1, (j + 1) * nx + i
            f.write("3 %d %d %d\n3 %d %d %d\n" % (a, b, c, a, c, d))
PY
"$ffit" sample "$work/arc-ridge.off" --out "$work/arc-ridge.xyz" --points 30000 --noise 0.01 --seed 5 2>/dev/null
"$ffit" extend "$work/arc-ridge.xyz" --template ridge --start 0.3,10,0.5 --json "$work/ridge.json" --steps-csv "$work/ridge.csv" \
  --mesh "$work/ridge.ply" 2>"$work/ridge.err"
[ $? -eq 0 ] && pass || fail "extend --template ridge did not succeed: $(tail -1 "$work/ridge.err")"
python3 - "$work/ridge.json" "$work/ridge.csv" <<'PY' && pass || fail "the ridge track's report is wrong"
import json, math, sys
r = json.load(open(sys.argv[1]))
steps = r["steps"]
assert r["template"] == "ridge" and r["stopped_because"] == "left_region" and r["stopped_back"] == "left_region", r
assert len(steps) >= 20, len(steps)
for s in steps:
    assert set(s) >= {"index", "center", "axis", "normal", "height", "half_width", "objective", "time_s"}, s
    assert abs(s["height"] / 0.5 - 1) < 0.05 and abs(s["half_width"] - 1) < 0.05, s
    assert abs(math.hypot(s["center"][0], s["center"][1]) - 10) < 0.05, s["center"]
lines = open(sys.argv[2]).read().splitlines()
assert lines[0].startswith("index,x,y,z,axis_x,axis_y,axis_z,normal_x") and len(lines) == len(steps) + 1
PY
[ -s "$work/ridge.ply" ] && pass || fail "extend --template ridge --mesh wrote no swept strip"
# deform on the ridge's track: the mesh made 1.6 times as high along the crest, then its
# crest waved sideways; the mesh keeps its faces and its vertices' places in the plane, the crest rises
"$ffit" extend "$work/arc-ridge.off" --template ridge --start 0.3,10,0.5 --json "$work/ridge-mesh.json" 2>/dev/null
"$ffit" deform "$work/arc-ridge.off" --fit "$work/ridge-mesh.json" --scale height=1.6 --out "$work/ridge-high.off" 2>"$work/deform.err" \
  && pass || fail "deform --scale height= of a ridge track did not succeed: $(tail -1 "$work/deform.err")"
"$ffit" deform "$work/arc-ridge.off" --fit "$work/ridge-mesh.json" --wave 0.5,6 --out "$work/ridge-wave.off" 2>"$work/deform.err" \
  && pass || fail "deform --wave of a ridge track did not succeed: $(tail -1 "$work/deform.err")"
python3 - "$work/arc-ridge.off" "$work/ridge-high.off" "$work/ridge-wave.off" <<'PY' && pass || fail "deform of a ridge track moved the wrong points"
import math, sys
def read(path):
    lines = open(path).read().split("\n")
    n, m = map(int, lines[1].split()[:2])
    return [tuple(map(float, l.split()[:3])) for l in lines[2:2 + n]], [tuple(map(int, l.split())) for l in lines[2 + n:2 + n + m]]
(a, fa), (b, fb), (c, fc) = read(sys.argv[1]), read(sys.argv[2]), read(sys.argv[3])
assert len(a) == len(b) == len(c) and fa == fb == fc
# along the fitted normals (within a degree or two of z) only: the surface keeps its places in the
# plane (within 3% of the ridge's height; the wave lowers the crest along one normal and raises
# it along another)
for p, q in list(zip(a, b)) + list(zip(a, c)):
    assert math.hypot(q[0] - p[0], q[1] - p[1]) <= 0.03 * 0.5, (p, q)
# the crest in the middle (the edit fades in over 2 half-widths from the track's ends) 1.6 x 0.5 high
top = [q[2] for p, q in zip(a, b) if abs(p[0]) < 4 and abs(math.hypot(p[0], p[1]) - 10) < 0.02]
assert top and all(abs(z / 0.8 - 1) < 0.05 for z in top), top[:5]
# away from the ridge (beyond 1.5 half-widths and the wave) nothing moved
assert all(p == q for p, q in zip(a, c) if abs(math.hypot(p[0], p[1]) - 10) > 2.2)
# the wave moved the crest: somewhere the old crest is lowered by over half its height
assert max(p[2] - q[2] for p, q in zip(a, c)) > 0.25
PY
expect_error "extend: an unknown estimator" "unknown estimator 'cubic'" extend "$aorta" --template tube --start 218.5,150,25 --estimator cubic

# deform: the bundled figure-eight tube tracked, then made 80% thicker; a mesh keeps its faces
tube="$data/samples/figure-eight-tube.off"
"$ffit" extend "$tube" --template tube --start 17,0,0 --json "$work/tube.json" 2>/dev/null
[ $? -eq 0 ] && grep -q '"stopped_because": "closed_loop"' "$work/tube.json" && pass || fail "the figure-eight tube is not tracked round"
"$ffit" deform "$tube" --fit "$work/tube.json" --scale radius=1.8 --out "$work/thick.off" --json "$work/thick.json" 2>"$work/deform.err"
[ $? -eq 0 ] && pass || fail "deform --scale radius=1.8 did not succeed: $(tail -1 "$work/deform.err")"
python3 - "$tube" "$work/thick.off" "$work/thick.json" <<'PY' && pass || fail "deform changed the faces or did not thicken the tube"
import json, math, sys
def off(path):
    t = open(path).read().split()
    nv, nf = int(t[1]), int(t[2])
    v = [tuple(map(float, t[4 + 3 * i:7 + 3 * i])) for i in range(nv)]
    f = t[4 + 3 * nv:]
    return v, f
(v0, f0), (v1, f1) = off(sys.argv[1]), off(sys.argv[2])
assert f0 == f1 and len(v0) == len(v1)
r = json.load(open(sys.argv[3]))
assert r["moved"] == len(v0) and r["edits"] == [{"scale": "radius", "factor": 1.8}], r
# far from the crossing the wall's distance to the tube's own centerline grew 1.8 times:
# ring 120 of 480 sits at the far end of a lobe, around (16, 0, 0)
ring = range(120 * 32, 121 * 32)
c0 = [sum(v0[i][k] for i in ring) / 32 for k in range(3)]
c1 = [sum(v1[i][k] for i in ring) / 32 for k in range(3)]
ratio = [math.dist(v1[i], c1) / math.dist(v0[i], c0) for i in ring]
assert all(abs(x - 1.8) < 0.03 for x in ratio), ratio
PY
"$ffit" deform "$tube" --fit "$work/tube.json" --scale radius=1.8 --wave 1.2,12 --straighten --out "$work/all.off" --json "$work/all.json" 2>/dev/null
[ $? -eq 0 ] && python3 -c "import json,sys; assert [('scale' if 'scale' in e else 'wave') if isinstance(e, dict) else e for e in json.load(open(sys.argv[1]))['edits']] == ['scale', 'wave', 'straighten']" "$work/all.json" \
  && pass || fail "deform does not take edits in the order given"
rm -f "$work/never.off"
expect_error "deform: a parameter the tube lacks" "a tube has no parameter 'height' (radius_u, radius_v, radius)" deform "$tube" --fit "$work/tube.json" --scale height=2 --out "$work/never.off"
expect_error "deform: no edit" "no edit given" deform "$tube" --fit "$work/tube.json" --out "$work/never.off"
expect_error "deform: a bad factor" "--scale 'radius=-1': the factor must be positive" deform "$tube" --fit "$work/tube.json" --scale radius=-1 --out "$work/never.off"
expect_error "deform: a bad wave" "--wave '1': expected AMPLITUDE,WAVELENGTH" deform "$tube" --fit "$work/tube.json" --wave 1 --out "$work/never.off"
echo '{"template": "bump"' >"$work/broken.json"
expect_error "deform: a broken report" "$work/broken.json: is not a JSON report" deform "$tube" --fit "$work/broken.json" --scale height=2 --out "$work/never.off"
expect_error "deform: a missing report" "$work/absent.json: cannot be opened" deform "$tube" --fit "$work/absent.json" --scale height=2 --out "$work/never.off"
sed 's/"closed": true/"closed": "yes"/' "$work/tube.json" >"$work/badtype.json"
expect_error "deform: a report with a wrong type" "$work/badtype.json: 'closed' is not true or false" deform "$tube" --fit "$work/badtype.json" --scale radius=2 --out "$work/never.off"
sed 's/"template": "tube"/"template": "cone"/' "$work/tube.json" >"$work/cone.json"
expect_error "deform: a report of an unknown template" "$work/cone.json: names an unknown template 'cone'" deform "$tube" --fit "$work/cone.json" --scale radius=2 --out "$work/never.off"
expect_error "deform: an output it cannot write" "$work/never.stl: unknown output ending 'stl'" deform "$tube" --fit "$work/tube.json" --scale radius=2 --out "$work/never.stl"
[ ! -e "$work/never.off" ] && [ ! -e "$work/never.stl" ] && pass || fail "a failing deform wrote its --out file"
rm -f "$work/half.csv" "$work/half.svg"
expect_error "extend: a mesh ending it cannot write" "$work/half.stl: unknown output ending 'stl'" extend "$tube" --template tube --start 17,0,0 \
  --steps-csv "$work/half.csv" --plot "$work/half.svg" --mesh "$work/half.stl"
[ ! -e "$work/half.csv" ] && [ ! -e "$work/half.svg" ] && pass || fail "a failing extend wrote its CSV or plot"
# a peak of three_peaks lowered to half its fitted height: points beyond its patch's footprint stay
# put, and its top (19.7 above its base, more than half its patch) comes down with the rest
"$ffit" fit "$data/cgal/three_peaks.off" --template bump --roi sphere:-4.5,6,13,5.5 --json "$work/peak.json" 2>/dev/null
"$ffit" deform "$data/cgal/three_peaks.off" --fit "$work/peak.json" --scale height=0.5 --out "$work/lower.off" --json "$work/lower.json" 2>/dev/null
python3 - "$data/cgal/three_peaks.off" "$work/lower.off" "$work/peak.json" "$work/lower.json" <<'PY' && pass || fail "lowering a peak moved points beyond its patch, or none"
import json, math, sys
def points(path):
    t = open(path).read().split()
    return [tuple(map(float, t[4 + 3 * i:7 + 3 * i])) for i in range(int(t[1]))]
a, b = points(sys.argv[1]), points(sys.argv[2])
fit = json.load(open(sys.argv[3]))
patch, n = fit["patch"], fit["params"]["normal"]
reach = math.hypot(patch["length_x"], patch["length_y"]) / 2
def across(p):  # the distance from the patch's center in its base plane
    d = [x - c for x, c in zip(p, patch["center"])]
    h = sum(x * y for x, y in zip(d, n))
    return math.sqrt(max(sum(x * x for x in d) - h * h, 0))
assert json.load(open(sys.argv[4]))["moved"] > 0
assert all(p == q for p, q in zip(a, b) if across(p) > reach * 1.0001 + 1e-9)
# (half its height near its apex: 9.9; its points there stayed put while the edit faded at half the
# patch's side above the base plane, and the largest move was 2.2)
assert json.load(open(sys.argv[4]))["largest_move"] > 0.7 * 0.5 * abs(fit["params"]["height"]), json.load(open(sys.argv[4]))["largest_move"]
PY

# --- the bad-input catalogue (docs/reliability.md): each through the CLI ------------------------
# unreadable: as root, permissions do not stop reads, so the run drops to 'nobody'
printf '0 0 0\n1 0 0\n0 1 0\n' >"$work/locked.xyz"
chmod 000 "$work/locked.xyz"
if [ "$(id -u)" -eq 0 ] && command -v setpriv >/dev/null && id nobody >/dev/null 2>&1; then
  chmod 755 "$work"
  setpriv --reuid=nobody --regid=nogroup --clear-groups "$ffit" distance "$work/locked.xyz" "$good" --json - >"$work/stdout" 2>"$work/stderr"
  status=$?
  chmod 700 "$work"
  [ $status -eq 2 ] && grep -q "$work/locked.xyz: cannot be opened for reading" "$work/stderr" && [ "$(wc -l <"$work/stderr")" -eq 1 ] \
    && pass || fail "unreadable file: status $status, $(cat "$work/stderr")"
else
  expect_error "unreadable file" "$work/locked.xyz: cannot be opened for reading" distance "$work/locked.xyz" "$good"
fi
for e in ply off stl obj; do : >"$work/empty.$e"; expect_error "empty .$e" "$work/empty.$e: file is empty" distance "$work/empty.$e" "$good"; done
# truncated binary PLY (a scan ffit wrote) and binary STL (vmtk's aorta)
"$ffit" sample "$good" --out "$work/knot-scan.ply" --points 2000 2>/dev/null
head -c 20000 "$work/knot-scan.ply" >"$work/cut.ply"
expect_error "truncated binary PLY" "$work/cut.ply: is truncated: its header declares 2000 vertices and 0 faces" distance "$work/cut.ply" "$good"
head -c 30000 "$data/vmtk/aorta-surface.stl" >"$work/cut.stl"
expect_error "truncated binary STL" "$work/cut.stl: is truncated: its header declares" distance "$work/cut.stl" "$good"
head -c 50 "$data/vmtk/aorta-surface.stl" >"$work/stub.stl"
expect_error "binary STL shorter than its header" "$work/stub.stl: is truncated: a binary STL file has an 84-byte header" distance "$work/stub.stl" "$good"
# the wrong ending for the content
cp "$good" "$work/knot.ply"
expect_error "OFF named .ply" "$work/knot.ply: holds an OFF file, not PLY" distance "$work/knot.ply" "$good"
cp "$work/knot-scan.ply" "$work/scan.off"
expect_error "PLY named .off" "$work/scan.off: holds a PLY file, not OFF" distance "$work/scan.off" "$good"
cp "$data/vmtk/aorta-surface.stl" "$work/aorta.obj"
expect_error "binary STL named .obj" "$work/aorta.obj: holds an STL file, not OBJ" distance "$work/aorta.obj" "$good"
cp "$good" "$work/knot.stl"
expect_error "OFF named .stl" "$work/knot.stl: holds an OFF file, not STL" distance "$work/knot.stl" "$good"
cp "$good" "$work/knot.xyz"
expect_error "OFF named .xyz" "$work/knot.xyz: holds an OFF file, not XYZ" distance "$work/knot.xyz" "$good"
# garbage bytes (fixed seed), under every ending
for e in xyz ply off obj stl; do
  python3 -c "import random, sys; random.seed(3); sys.stdout.buffer.write(bytes(random.randrange(256) for _ in range(4096)))" >"$work/garbage.$e"
  expect_error "garbage .$e" "$work/garbage.$e: " distance "$work/garbage.$e" "$good"
done
printf 'OFF\n3 1 0\n0 0 0\nnan 1 0\n0 1 0\n3 0 1 2\n' >"$work/nan.off"
expect_error "NaN in an OFF" "$work/nan.off: point 1 has a non-finite coordinate" distance "$work/nan.off" "$good"
printf 'v 0 0 0\nv 1 inf 0\nv 0 1 0\nf 1 2 3\n' >"$work/inf.obj"
expect_error "Inf in an OBJ" "$work/inf.obj: " distance "$work/inf.obj" "$good"
printf '1 2 3\n' >"$work/one.xyz"
expect_error "a single point" "$work/one.xyz: the region holds 1 point; at least 10 are needed" recognize "$work/one.xyz"
expect_error "a single point to extend" "$work/one.xyz: " extend "$work/one.xyz" --template tube --start 1,2,3
# polygon faces in OBJ and PLY too
printf 'v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n' >"$work/quad.obj"
expect_error "polygon face in an OBJ" "$work/quad.obj: face 0 has 4 vertices" distance "$work/quad.obj" "$good"
printf 'ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n' >"$work/quad.ply"
expect_error "polygon face in a PLY" "$work/quad.ply: face 0 has 4 vertices" distance "$work/quad.ply" "$good"
printf 'OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 5\n' >"$work/index.off"
expect_error "face index out of range" "$work/index.off: face 0 refers to vertex 5 of 3" distance "$work/index.off" "$good"
printf 'ply\nformat binary_little_endian 1.0\nelement vertex 99999999999\nproperty float x\nproperty float y\nproperty float z\nend_header\n' >"$work/claim.ply"
expect_error "a header claiming more than the limit" "$work/claim.ply: declares 99999999999 vertices, more than the limit of 20000000 points" distance "$work/claim.ply" "$good"
expect_error "above --max-points" "$good: declares 2080 vertices, more than the limit of 1000 points (--max-points)" distance "$good" "$good" --max-points 1000
expect_error "a bad --max-points" "--max-points: expected a positive whole number" distance "$good" "$good" --max-points 0

# merely unusual input: a correct result
# a Klein bottle (non-orientable, ../shared/data/mfem) is at distance 0 from itself, and sampled
klein="$data/mfem/klein_bottle.off"
"$ffit" distance "$klein" "$klein" --json "$work/klein.json" 2>/dev/null
[ $? -eq 0 ] && grep -Eq '"mdhd_ab": 0(\.0+)?(e[-+0-9]+)?,' "$work/klein.json" && pass || fail "a Klein bottle is not at distance 0 from itself"
"$ffit" sample "$klein" --out "$work/klein.xyz" --points 3000 2>"$work/stderr"
[ $? -eq 0 ] && [ "$(wc -l <"$work/klein.xyz")" -eq 3000 ] && pass || fail "a Klein bottle is not sampled: $(cat "$work/stderr")"
"$ffit" distance "$work/klein.xyz" "$klein" --json "$work/klein-scan.json" 2>/dev/null
python3 -c "import json, sys; r = json.load(open(sys.argv[1])); assert r['mdhd_ab'] < 1e-9, r" "$work/klein-scan.json" \
  && pass || fail "the Klein bottle's samples are off its surface"
# non-manifold: three triangles on one edge (a book) and two fans sharing one vertex (a bow tie)
printf 'OFF\n7 5 0\n0 0 0\n0 0 1\n1 0 0\n-1 0 0\n0 1 0\n1 1 1\n1 1 2\n3 0 1 2\n3 1 0 3\n3 0 1 4\n3 1 5 6\n3 1 6 5\n' >"$work/book.off"
printf '0 0 0.5\n0.5 0 0.5\n0 0.3 0.5\n1 1 1.5\n' >"$work/near-book.xyz"
"$ffit" distance "$work/near-book.xyz" "$work/book.off" --json "$work/book.json" 2>"$work/stderr"
python3 -c "
import json, sys
r = json.load(open(sys.argv[1]))
# the points lie on the book's pages, the last on the doubled triangle
assert r['mdhd_ab'] < 1e-12, r
assert r['b']['faces'] == 5, r" "$work/book.json" && pass || fail "distance to a non-manifold mesh is wrong: $(cat "$work/stderr")"
# degenerate faces (a repeated index, three collinear corners) change no distance
python3 - "$good" "$work/degenerate.off" <<'PY'
import sys
t = open(sys.argv[1]).read().split()
nv, nf = int(t[1]), int(t[2])
v = t[4:4 + 3 * nv]
f = [t[4 + 3 * nv + 4 * i:4 + 3 * nv + 4 * i + 4] for i in range(nf)]
with open(sys.argv[2], "w") as out:
    out.write("OFF\n%d %d 0\n" % (nv + 1, nf + 2))
    for i in range(nv):
        out.write(" ".join(v[3 * i:3 * i + 3]) + "\n")
    a = [float(x) for x in v[0:3]]; b = [float(x) for x in v[3:6]]
    out.write("%r %r %r\n" % tuple((a[k] + b[k]) / 2 for k in range(3)))  # the midpoint of vertices 0 and 1
    for face in f:
        out.write(" ".join(face) + "\n")
    out.write("3 0 0 1\n3 0 1 %d\n" % nv)
PY
"$ffit" distance "$good" "$work/degenerate.off" --json "$work/degenerate.json" 2>"$work/stderr"
python3 -c "import json, sys; r = json.load(open(sys.argv[1])); assert r['mdhd_ab'] < 1e-12 and r['mdhd_ba'] < 1e-12, r" "$work/degenerate.json" \
  && pass || fail "degenerate faces changed a distance: $(cat "$work/stderr")"
# coordinates 1e7 from the origin: the same recognition, the same parameters moved along
python3 - "$peak" "$work/far-peaks.off" <<'PY'
import sys
t = open(sys.argv[1]).read().split()
nv, nf = int(t[1]), int(t[2])
with open(sys.argv[2], "w") as out:
    out.write("OFF\n%d %d 0\n" % (nv, nf))
    for i in range(nv):
        out.write(" ".join("%.17g" % (float(t[4 + 3 * i + k]) + 1e7) for k in range(3)) + "\n")
    at = 4 + 3 * nv
    for i in range(nf):
        out.write(" ".join(t[at:at + 4]) + "\n")
        at += 4
PY
if full; then
# (a sphere of 7 rather than the main job's 5.5: there the bump runs to the ends of its maps, the
# optimum is flat and BFGS's path, and with it the center, follows roundings in the last digit)
"$ffit" recognize "$peak" --roi sphere:-4.5,6,13,7 --json "$work/near7.json" 2>/dev/null
"$ffit" recognize "$work/far-peaks.off" --roi sphere:9999995.5,10000006,10000013,7 --json "$work/far.json" 2>/dev/null
[ $? -eq 0 ] && python3 - "$work/near7.json" "$work/far.json" <<'PY' && pass || fail "coordinates 1e7 from the origin change the recognition"
import json, sys
near, far = (json.load(open(p)) for p in sys.argv[1:3])
assert near["type"] == far["type"] == "bump", far["type"]
a = [c for c in near["candidates"] if c["template"] == "bump"][0]["params"]
b = [c for c in far["candidates"] if c["template"] == "bump"][0]["params"]
assert all(abs(b["center"][k] - 1e7 - a["center"][k]) < 1e-3 for k in range(3)), (a["center"], b["center"])
for key in ("height", "radius_u", "radius_v"):
    assert abs(b[key] / a[key] - 1) < 1e-3, (key, a[key], b[key])
PY
# every point of the peak twice: the same bump
python3 - "$peak" "$work/twice.xyz" <<'PY'
import sys
t = open(sys.argv[1]).read().split()
with open(sys.argv[2], "w") as out:
    for i in range(int(t[1])):
        line = " ".join(t[4 + 3 * i:7 + 3 * i]) + "\n"
        out.write(line + line)
PY
"$ffit" recognize "$work/twice.xyz" --roi "$roi" --json "$work/twice.json" 2>/dev/null
[ $? -eq 0 ] && python3 - "$work/rec.json" "$work/twice.json" <<'PY' && pass || fail "duplicated points change the recognized bump"
import json, sys
once, twice = (json.load(open(p)) for p in sys.argv[1:3])
assert twice["type"] == "bump", twice["type"]
a = [c for c in once["candidates"] if c["template"] == "bump"][0]["params"]
b = [c for c in twice["candidates"] if c["template"] == "bump"][0]["params"]
for key in ("height", "radius_u", "radius_v"):
    assert abs(b[key] / a[key] - 1) < 0.02, (key, a[key], b[key])
PY
fi
# coplanar only: a plane holds no feature, and no tube to track
for i in $(seq 0 19); do for j in $(seq 0 19); do echo "$i $j 5"; done; done >"$work/plane.xyz"
"$ffit" recognize "$work/plane.xyz" --json "$work/plane.json" 2>/dev/null
[ $? -eq 0 ] && grep -q '"type": "none"' "$work/plane.json" && pass || fail "a plane is not recognized as none"
"$ffit" extend "$work/plane.xyz" --template tube --start 10,10,5 --json "$work/plane-tube.json" 2>/dev/null
# (a start not seen round, 5 twelfths of the way or more, ends at the gate at once;
# before, the tube grew along the plane until the data ran out, left_region)
[ $? -eq 1 ] && grep -Eq '"stopped_because": "(gate|left_region)"' "$work/plane-tube.json" && pass || fail "a tube tracked on a plane does not fail with a reason"
# no feature: uniform noise in a box is none, not a confident bump
python3 -c "
import random
random.seed(1)
print('\n'.join('%.6f %.6f %.6f' % tuple(random.uniform(-5, 5) for _ in range(3)) for _ in range(3000)))" >"$work/cloud.xyz"
"$ffit" recognize "$work/cloud.xyz" --json "$work/cloud.json" 2>/dev/null
[ $? -eq 0 ] && grep -q '"type": "none"' "$work/cloud.json" && pass || fail "a cloud of noise is recognized as a feature: $(grep -m1 '"type"' "$work/cloud.json")"

# contradictory flags
expect_error "two outputs to one file" "--mesh and --distances name the same file" fit "$peak" --roi "$roi" --template bump --mesh "$work/same.ply" --distances "$work/same.ply"
cp "$peak" "$work/input.off"
expect_error "an output over the input" "--out '$work/input.off' is the input INPUT" deform "$work/input.off" --fit "$work/peak.json" --scale height=2 --out "$work/input.off"
cmp -s "$peak" "$work/input.off" && pass || fail "deform touched its input"
expect_error "an output in a folder that is not there" "--mesh '$work/nowhere/fit.ply': its folder '$work/nowhere' does not exist" fit "$peak" --roi "$roi" --template bump --mesh "$work/nowhere/fit.ply"
mkdir -p "$work/a-folder.ply"
expect_error "an output onto a folder" "--mesh '$work/a-folder.ply' is a folder" fit "$peak" --roi "$roi" --template bump --mesh "$work/a-folder.ply"
expect_error "a flag given twice" "option '--roi' cannot be specified more than once" fit "$peak" --template bump --roi "$roi" --roi "$roi"
expect_error "no iterations" "--max-iterations must be at least 1" fit "$peak" --roi "$roi" --template bump --max-iterations 0

# --- degenerate fits ----------------------------------------------------------------------------
# the iteration limit: the report says converged: false, and the status is 1
"$ffit" fit "$peak" --roi "$roi" --template bump --max-iterations 2 --json "$work/limit.json" 2>"$work/stderr"
status=$?
[ $status -eq 1 ] && grep -q '"converged": false' "$work/limit.json" && grep -q '"status": "max_iterations"' "$work/limit.json" \
  && grep -q "did not converge" "$work/stderr" && pass || fail "a fit at its iteration limit: status $status, $(grep converged "$work/limit.json")"
# determinism: fit and extend give the same JSON, but for the times, on 1 and 2 threads and run again
if full; then
  for t in 1 2 2; do "$ffit" fit "$peak" --roi "$roi" --template hole --threads $t --json "$work/det-fit$t.json" 2>/dev/null; done
  cmp -s <(grep -v time_s "$work/det-fit1.json") <(grep -v time_s "$work/det-fit2.json") && pass || fail "fit answers differently on 1 and 2 threads"
  for t in 1 2; do "$ffit" extend "$tube" --template tube --start 17,0,0 --threads $t --json "$work/det-ext$t.json" 2>/dev/null; done
  cmp -s <(grep -v time_s "$work/det-ext1.json") <(grep -v time_s "$work/det-ext2.json") && pass || fail "extend answers differently on 1 and 2 threads"
fi

# Ctrl-C (SIGINT) at any moment of an extend: either the run completes (status 0, every output
# there) or it stops (status 130, one line, no output file, not even a temporary one). Sent early,
# the signal must stop it; the stop in the middle of tracking is tested in test_robustness.cpp.
interrupted=0
# (a background job of a script starts with SIGINT ignored until ffit's main sets its handler: a
# signal sent before that, as under the sanitizers' slow start, is lost, so there they come later)
delays="0.02 0.05 0.1 0.2 0.4 0.8"
full || delays="0.05 1 3"
for delay in $delays; do
  rm -f "$work"/stop.*
  "$ffit" extend "$tube" --template tube --start 17,0,0 --step 0.1 --max-steps 100000 --json "$work/stop.json" \
    --steps-csv "$work/stop.csv" --mesh "$work/stop.ply" --plot "$work/stop.svg" 2>"$work/stop.err" &
  pid=$!
  sleep $delay
  kill -INT $pid 2>/dev/null
  wait $pid
  status=$?
  left=$(ls "$work" | grep '^stop\.' | grep -v '^stop.err$' | tr '\n' ' ')
  if [ $status -eq 130 ]; then
    interrupted=$((interrupted + 1))
    [ "$(tail -1 "$work/stop.err")" = "ffit extend: interrupted; no output written" ] && [ -z "$left" ] && pass \
      || fail "Ctrl-C after $delay s: $(tail -1 "$work/stop.err"), left $left"
  elif [ $status -eq 0 ]; then
    [ "$left" = "stop.csv stop.json stop.ply stop.svg " ] && pass || fail "a run that completed after a late Ctrl-C wrote $left"
  else
    fail "Ctrl-C after $delay s: status $status, $(tail -1 "$work/stop.err")"
  fi
done
[ $interrupted -ge 1 ] && pass || fail "no Ctrl-C stopped an extend"

# --- the bad-input catalogue, round two (an adversarial probe's classes) -------------
# expect_refused NAME SUBSTRING ARGS...: exit 2, one stderr line containing SUBSTRING, nothing on
# stdout; the caller checks its own output files.
expect_refused() {
  local name=$1 substring=$2
  shift 2
  "$ffit" "$@" >"$work/stdout" 2>"$work/stderr"
  local status=$?
  if [ "$status" -ne 2 ]; then fail "$name: exit status $status, expected 2: $(cat "$work/stderr")"; return; fi
  if [ "$(wc -l <"$work/stderr")" -ne 1 ]; then fail "$name: not one line on stderr: $(cat "$work/stderr")"; return; fi
  if ! grep -qF -- "$substring" "$work/stderr"; then fail "$name: stderr lacks '$substring': $(cat "$work/stderr")"; return; fi
  if [ -s "$work/stdout" ]; then fail "$name: printed on stdout"; return; fi
  pass
}
scan="$data/samples/paraboloid-scan.xyz"
mesh="$data/cgal/paraboloid_2x2_plus_y2.off"
# 1. outputs onto special files are written to, not replaced (a device, a pipe, a link, stdout)
if [ "$(id -u)" -eq 0 ]; then
  mknod "$work/null" c 1 3
  "$ffit" distance "$scan" "$mesh" --json "$work/null" 2>/dev/null
  [ $? -eq 0 ] && [ -c "$work/null" ] && pass || fail "an output onto a character device replaced it"
fi
ln -s /dev/null "$work/to-null.json"
"$ffit" distance "$scan" "$mesh" --json "$work/to-null.json" 2>/dev/null
[ $? -eq 0 ] && [ -L "$work/to-null.json" ] && [ -c /dev/null ] && pass || fail "an output through a link to /dev/null replaced something"
"$ffit" distance "$scan" "$mesh" --json /dev/full 2>"$work/stderr"
[ $? -eq 1 ] && grep -q "/dev/full: writing failed (No space left on device)" "$work/stderr" && pass || fail "a report onto /dev/full: $(cat "$work/stderr")"
"$ffit" distance "$scan" "$mesh" --json /dev/stdout >"$work/via-stdout.json" 2>/dev/null
[ $? -eq 0 ] && python3 -c "import json,sys; json.load(open(sys.argv[1]))" "$work/via-stdout.json" && [ -c /dev/null ] && pass || fail "--json /dev/stdout"
echo "before" >"$work/appended.log"
"$ffit" distance "$scan" "$mesh" --json /dev/stdout >>"$work/appended.log" 2>/dev/null
[ "$(head -1 "$work/appended.log")" = before ] && grep -q mdhd_ab "$work/appended.log" && pass || fail "--json /dev/stdout >> a log did not append"
mkfifo "$work/report.fifo"
cat "$work/report.fifo" >"$work/from-fifo.json" &
reader=$!
"$ffit" distance "$scan" "$mesh" --json "$work/report.fifo" 2>/dev/null
status=$?
wait $reader
[ $status -eq 0 ] && [ -p "$work/report.fifo" ] && grep -q mdhd_ab "$work/from-fifo.json" && pass || fail "an output onto a named pipe"
echo old >"$work/real.json"
ln -s real.json "$work/link.json"
"$ffit" distance "$scan" "$mesh" --json "$work/link.json" 2>/dev/null
[ -L "$work/link.json" ] && grep -q mdhd_ab "$work/real.json" && pass || fail "an output through a symbolic link replaced the link"
expect_refused "an output on /proc" "--json '/proc/ffit.json': its folder '/proc' is on /proc, a kernel file system" distance "$scan" "$mesh" --json /proc/ffit.json
expect_refused "an output on /sys" "is on /sys, a kernel file system" distance "$scan" "$mesh" --json /sys/kernel/ffit.json
long=$(printf 'n%.0s' $(seq 1 250))
"$ffit" distance "$scan" "$mesh" --json "$work/$long.json" 2>"$work/stderr"
[ $? -eq 0 ] && [ -s "$work/$long.json" ] && pass || fail "an output name of 255 bytes: $(cat "$work/stderr")"
rm -f "$work/$long.json"
expect_refused "an output name too long" "cannot be written (File name too long)" distance "$scan" "$mesh" --json "$work/${long}xx.json"
# 2. featureless regions: none, and a fit of a type that is not there exits 1 (never 2)
python3 - "$work" <<'PY'
import random, sys
for seed in range(3):
    for k, noise in enumerate([0.0001, 0.003, 0.03]):
        random.seed(seed * 10 + k)
        with open("%s/plate-%d-%d.xyz" % (sys.argv[1], seed, k), "w") as f:
            for i in range(1600):
                f.write("%.6f %.6f %.6f\n" % (random.uniform(-8, 8), random.uniform(-8, 8), random.gauss(0, noise)))
PY
plates_ok=1
# (quick: the first seed's three noise levels)
plates=("$work"/plate-*.xyz)
full || plates=("$work"/plate-0-*.xyz)
for f in "${plates[@]}"; do
  "$ffit" recognize "$f" --json "$work/plate.json" 2>/dev/null
  [ $? -eq 0 ] && grep -q '"type": "none"' "$work/plate.json" || plates_ok=0
  for t in bump ridge hole; do
    "$ffit" fit "$f" --template $t --json "$work/plate-fit.json" 2>/dev/null
    [ $? -eq 1 ] && grep -q '"found": false' "$work/plate-fit.json" || plates_ok=0
  done
done
[ $plates_ok -eq 1 ] && pass || fail "a flat plate is not none, or a fit on it does not fail as no feature"
# 3. a report to stdout that cannot be written fails (exit 1), for every command that prints one
# (quick: a flat plate's recognition, the peak's takes long)
if full; then "$ffit" recognize "$peak" --roi "$roi" >/dev/full 2>"$work/stderr"; else "$ffit" recognize "$work/plate-0-0.xyz" >/dev/full 2>"$work/stderr"; fi
[ $? -eq 1 ] && grep -q "stdout: writing failed (No space left on device)" "$work/stderr" && pass || fail "recognize > /dev/full: $(cat "$work/stderr")"
"$ffit" distance "$scan" "$mesh" >&- 2>"$work/stderr"
[ $? -eq 2 ] && grep -q "standard output is not open" "$work/stderr" && pass || fail "distance with stdout closed: $(cat "$work/stderr")"
# 4. one far point: the same fit; a placeholder coordinate is named
python3 - "$work" <<'PY'
import math, random, sys
random.seed(4)
pts = []
for i in range(3000):
    x, y = random.uniform(-8, 8), random.uniform(-8, 8)
    r2 = (x * x + y * y) / 9
    pts.append("%.6f %.6f %.6f" % (x, y, (1.5 * (1 - r2) ** 3 if r2 < 1 else 0) + random.gauss(0, 0.01)))
for name, extra in [("bump", None), ("glitch", "160000 0 0"), ("sentinel", "3.40282347e+38 0 0"), ("far", "1e30 6 13")]:
    with open("%s/%s.xyz" % (sys.argv[1], name), "w") as f:
        f.write("\n".join(pts + ([extra] if extra else [])) + "\n")
PY
"$ffit" fit "$work/glitch.xyz" --template bump --json "$work/glitch.json" 2>/dev/null
"$ffit" fit "$work/bump.xyz" --template bump --json "$work/noglitch.json" 2>/dev/null
python3 - "$work/noglitch.json" "$work/glitch.json" <<'PY' && pass || fail "a point 1e4 region sizes off spoils the fit"
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
assert b["region"]["detached"] == a["region"]["detached"] + 1 and b["converged"], b["region"]
for k in ("height", "radius_u", "radius_v"):
    assert abs(b["params"][k] / a["params"][k] - 1) < 1e-3, (k, a["params"][k], b["params"][k])
PY
expect_refused "a placeholder coordinate" "$work/sentinel.xyz: point 3000 has the coordinate 3.40282e+38 (the largest float, FLT_MAX)" recognize "$work/sentinel.xyz"
expect_refused "a point 1e29 region sizes off" "$work/far.xyz: point 3000 (1e+30, 6, 13) lies" recognize "$work/far.xyz"
# 5. malformed text
printf -- '-4,88 -4,87 0,003\n-4,80 -4,87 0,004\n' >"$work/comma.xyz"
expect_refused "decimal commas" "$work/comma.xyz: line 1 writes a number with a decimal comma ('-4,88')" distance "$work/comma.xyz" "$mesh"
printf 'ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0 1\n1 0 0 1\n0 1 0 1\n' >"$work/extra.ply"
expect_refused "a PLY line with a value too many" "$work/extra.ply: line 8 (vertex 0) holds 4 values, more than the 3 its header declares" distance "$work/extra.ply" "$mesh"
printf '\xef\xbb\xbf0 0 0\n1 0 0\n0 1 0\n' >"$work/bom.xyz"
"$ffit" distance "$work/bom.xyz" "$mesh" --json "$work/bom.json" 2>/dev/null
[ $? -eq 0 ] && grep -q '"points": 3' "$work/bom.json" && pass || fail "a UTF-8 BOM is not skipped"
printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\n' >"$work/points.obj"
"$ffit" distance "$work/points.obj" "$mesh" --json "$work/obj.json" 2>/dev/null
[ $? -eq 0 ] && grep -q '"kind": "points"' "$work/obj.json" && pass || fail "a points-only OBJ is not a point set"
# 6. one output under two spellings; '-' only for text outputs, once
mkdir -p "$work/sub"
expect_refused "./x and x" "--mesh and --distances name the same file" fit "$peak" --roi "$roi" --template bump --mesh "$work/./twice.ply" --distances "$work/sub/../twice.ply"
expect_refused "--steps-csv - beside the report on stdout" "--json and --steps-csv both write to standard output" extend "$tube" --template tube --start 17,0,0 --steps-csv -
expect_refused "--mesh - beside the report on stdout" "--json and --mesh both write to standard output" fit "$peak" --roi "$roi" --template bump --mesh -
"$ffit" fit "$peak" --roi "$roi" --template bump --mesh - --json /dev/null 2>/dev/null | head -c 3 | grep -q ply && pass || fail "--mesh - does not write a PLY to stdout"
"$ffit" fit "$peak" --roi "$roi" --template bump --mesh /dev/null --distances /dev/null --json /dev/null 2>/dev/null
[ $? -eq 0 ] && [ -c /dev/null ] && pass || fail "--mesh /dev/null (a device without an ending: binary PLY)"
echo old >"$work/linked.json"
ln "$work/linked.json" "$work/other-name.json"
"$ffit" distance "$scan" "$mesh" --json "$work/linked.json" 2>/dev/null
grep -q mdhd_ab "$work/other-name.json" && pass || fail "a hard-linked output was replaced: its other name keeps the old content"
"$ffit" extend "$tube" --template tube --start 17,0,0 --steps-csv - --json "$work/csv.json" >"$work/steps.csv" 2>/dev/null
[ $? -eq 0 ] && head -1 "$work/steps.csv" | grep -q "^index,x,y,z" && [ ! -e ./- ] && pass || fail "--steps-csv - does not write the CSV to stdout"
ln -s "$(realpath "$peak")" "$work/peak-link.off"
expect_refused "an output through a link onto the input" "is the input INPUT: ffit does not overwrite its inputs" deform "$peak" --fit "$work/peak.json" --scale height=2 --out "$work/peak-link.off"
# 7. deform with the report of another input
expect_refused "deform with another input's report" "$work/tube.json: was made from '$tube'" deform "$work/bom.xyz" --fit "$work/tube.json" --scale radius=2 --out "$work/other.xyz"
[ ! -e "$work/other.xyz" ] && pass || fail "a refused deform wrote its output"
cp "$tube" "$work/renamed.off"
"$ffit" deform "$work/renamed.off" --fit "$work/tube.json" --scale radius=1.2 --out "$work/renamed-out.off" --json /dev/null 2>/dev/null
[ $? -eq 0 ] && pass || fail "deform refuses a renamed copy of its input"
# 8. a named pipe as input: read once, nothing lost; with no writer it stops on SIGTERM
mkfifo "$work/in.xyz"
cat "$scan" >"$work/in.xyz" &
"$ffit" distance "$work/in.xyz" "$mesh" --json "$work/fifo-in.json" 2>/dev/null
"$ffit" distance "$scan" "$mesh" --json "$work/file-in.json" 2>/dev/null
cmp -s <(grep -v -e time_s -e '"file"' "$work/fifo-in.json") <(grep -v -e time_s -e '"file"' "$work/file-in.json") && pass || fail "a named pipe as input reads differently from the file"
mkfifo "$work/silent.xyz"
"$ffit" recognize "$work/silent.xyz" --json "$work/silent.json" 2>"$work/stderr" &
pid=$!
sleep 0.5
kill -TERM $pid
wait $pid
status=$?
[ $status -eq 130 ] && [ ! -e "$work/silent.json" ] && pass || fail "a pipe without a writer does not stop on SIGTERM: $status $(cat "$work/stderr")"
# 9. every count has a bound, checked before work
expect_refused "--points -1" "--points -1: expected a whole number from 1 to 20000000" sample "$mesh" --out "$work/s.xyz" --points -1
expect_refused "--points 0" "--points 0: expected a whole number from 1" sample "$mesh" --out "$work/s.xyz" --points 0
expect_refused "--threads 100000000" "--threads 100000000: expected a whole number from 0 to 1024" recognize "$peak" --threads 100000000
expect_refused "--max-iterations 1e9" "--max-iterations 1000000000: expected a whole number from 1 to 100000" fit "$peak" --template bump --max-iterations 1000000000
[ ! -e "$work/s.xyz" ] && pass || fail "a refused sample wrote its output"
# 10. non-finite values in and out
expect_refused "--noise inf" "--noise inf: expected a finite number" sample "$mesh" --out "$work/s.xyz" --noise inf
expect_refused "--step inf" "--step inf: expected a finite number" extend "$tube" --template tube --start 17,0,0 --step inf
expect_refused "--gate nan" "--gate nan: expected a finite number" extend "$tube" --template tube --start 17,0,0 --gate nan
expect_refused "--hausdorff-spacing -1" "--hausdorff-spacing must be 0 (automatic) or a positive length" distance "$scan" "$mesh" --hausdorff-spacing -1
expect_refused "--roi with a trailing comma" "--roi 'sphere:0,0,0,5,': an empty number" distance "$scan" "$mesh" --roi sphere:0,0,0,5,
expect_refused "--roi far off" "the region of interest selects 0 points" distance "$scan" "$mesh" --roi sphere:1e300,0,0,1e200
python3 - "$scan" "$mesh" "$work" <<'PY'
import sys
t = open(sys.argv[2]).read().split()
nv, nf = int(t[1]), int(t[2])
for s, name in [(1e200, "huge"), (1e-200, "tiny")]:
    with open("%s/%s.xyz" % (sys.argv[3], name), "w") as f:
        for line in open(sys.argv[1]):
            f.write(" ".join(repr(float(x) * s) for x in line.split()[:3]) + "\n")
    with open("%s/%s.off" % (sys.argv[3], name), "w") as f:
        f.write("OFF\n%d %d 0\n" % (nv, nf))
        for i in range(nv):
            f.write(" ".join(repr(float(x) * s) for x in t[4 + 3 * i:7 + 3 * i]) + "\n")
        f.write("".join(" ".join(t[4 + 3 * nv + 4 * i:8 + 3 * nv + 4 * i]) + "\n" for i in range(nf)))
PY
for s in huge tiny; do "$ffit" distance "$work/$s.xyz" "$work/$s.off" --json "$work/$s.json" 2>/dev/null; done
python3 - "$work/file-in.json" "$work/huge.json" "$work/tiny.json" <<'PY' && pass || fail "distances at 1e200 or 1e-200 are not the same distances scaled"
import json, sys
a, huge, tiny = (json.load(open(p)) for p in sys.argv[1:4])
for key in ("mdhd_ab", "mdhd_ba", "hausdorff", "sigma_ab"):
    assert abs(huge[key] / 1e200 / a[key] - 1) < 1e-6, (key, a[key], huge[key])
    assert abs(tiny[key] / 1e-200 / a[key] - 1) < 1e-6, (key, a[key], tiny[key])
PY
"$ffit" recognize "$work/huge.xyz" --json "$work/huge-rec.json" 2>/dev/null
# (null only where INTERFACE.md's standard_errors or the margin say the data bounds nothing)
[ $? -eq 0 ] && python3 - "$work/huge-rec.json" <<'PY' && pass || fail "recognize at 1e200 wrote null where a number belongs"
import json, sys
def walk(x, path):
    if x is None:
        assert "standard_errors" in path or path[-1] == "runner_up", path
    elif isinstance(x, dict):
        for k, v in x.items(): walk(v, path + [k])
    elif isinstance(x, list):
        for v in x: walk(v, path + ["[]"])
walk(json.load(open(sys.argv[1])), ["report"])
PY
"$ffit" deform "$tube" --fit "$work/tube.json" --scale radius=1e200 --out "$work/giant.off" --json "$work/giant.json" 2>/dev/null
[ $? -eq 0 ] && ! grep -q null "$work/giant.json" && ! grep -qi -e nan -e inf "$work/giant.off" && pass || fail "deform --scale radius=1e200 wrote null or non-finite numbers"
# 11. the Hausdorff spacing reported is the one achieved
"$ffit" distance "$scan" "$mesh" --hausdorff-spacing 0.01 --json "$work/fine.json" 2>/dev/null
python3 -c "
import json, sys
r = json.load(open(sys.argv[1]))
assert r['hausdorff_spacing_requested'] == 0.01 and 0 < r['hausdorff_spacing'] <= 0.01, r
assert r['hausdorff_samples'] <= 2 * 10**7, r" "$work/fine.json" && pass || fail "the Hausdorff spacing achieved is not reported"
# 12. messages that say what happened
expect_refused "a missing operand" "no INPUT given (usage: ffit recognize INPUT" recognize
printf '1 2 3\n' >"$work/underflow.xyz"; printf '1e-400 0 0\n' >>"$work/underflow.xyz"
expect_refused "an underflow" "line 2 has a number too small for a double to hold" distance "$work/underflow.xyz" "$mesh"
"$ffit" extend "$work/plate-0-0.xyz" --template tube --start 0,0,0 --json "$work/short-track.json" 2>"$work/stderr"
[ $? -eq 1 ] && grep -q "ffit extend: tracked 1 step only" "$work/stderr" && pass || fail "extend exits 1 without saying why: $(cat "$work/stderr")"
# a second round of probing: clusters of glitches, found: false reports, old reports, unconverged
# recognition, empty flags, the same pipe twice, streams of devices, tiny spacings, blocked writes
python3 - "$work" <<'PY'
import math, random, sys
random.seed(1)
pts = []
for i in range(3000):
    x, y = random.uniform(-8, 8), random.uniform(-8, 8)
    pts.append("%.3f %.3f %.4f" % (x + 5e5, y + 5.4e6, 2 * math.exp(-(x * x + y * y) / 4.5) + random.gauss(0, 0.01) + 300))
open(sys.argv[1] + "/utm.xyz", "w").write("\n".join(pts) + "\n")
open(sys.argv[1] + "/utm-glitches.xyz", "w").write("\n".join(pts) + "\n" + "0 0 0\n" * 300)
PY
"$ffit" fit "$work/utm.xyz" --template bump --json "$work/utm.json" 2>/dev/null
"$ffit" fit "$work/utm-glitches.xyz" --template bump --json "$work/utm-glitches.json" 2>/dev/null
python3 - "$work/utm.json" "$work/utm-glitches.json" <<'PY' && pass || fail "300 copies of a 0,0,0 glitch spoil the fit"
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
assert b["region"]["detached"] == 300, b["region"]
for k in ("height", "radius_u", "radius_v"):
    assert abs(b["params"][k] / a["params"][k] - 1) < 1e-6, (k, a["params"][k], b["params"][k])
PY
"$ffit" fit "$work/plate-0-0.xyz" --template bump --json "$work/nobump.json" 2>/dev/null
expect_refused "deform with a found: false report" "$work/nobump.json: is the report of a fit that found no such feature" deform "$work/plate-0-0.xyz" --fit "$work/nobump.json" --scale height=3 --out "$work/never.xyz"
python3 -c "import json, sys; d = json.load(open(sys.argv[1])); d.pop('input'); json.dump(d, open(sys.argv[2], 'w'))" "$work/peak.json" "$work/old.json"
expect_refused "deform with a report that does not say its input" "$work/old.json: does not say which scan it was made from" deform "$peak" --fit "$work/old.json" --scale height=0.5 --out "$work/never.off"
"$ffit" deform "$peak" --fit "$work/old.json" --scale height=0.5 --out "$work/old-out.off" --allow-other-input --json /dev/null 2>/dev/null
[ $? -eq 0 ] && pass || fail "--allow-other-input does not take an old report"
"$ffit" recognize "$peak" --roi "$roi" --max-iterations 5 --json "$work/unconverged.json" 2>"$work/stderr"
[ $? -eq 1 ] && grep -q '"converged": false' "$work/unconverged.json" && grep -q "did not converge, so the choice may be wrong" "$work/stderr" \
  && pass || fail "recognize from fits that did not converge: $(cat "$work/stderr")"
expect_refused "an empty flag" "--mesh is empty" fit "$peak" --template bump --mesh ""
expect_refused "an empty operand" "INPUT is an empty file name" fit "" --template bump
expect_refused "a folder's name" "--json '$work/nosub/' names a folder" distance "$scan" "$mesh" --json "$work/nosub/"
mkfifo "$work/twice.off"
expect_refused "one named pipe as both inputs" "are the same named pipe or device" distance "$work/twice.off" "$work/twice.off"
ln -s /dev/zero "$work/zero.stl"
expect_refused "a stream of zeros as an STL" "$work/zero.stl: holds more bytes than the 0 triangles its header declares" distance "$work/zero.stl" "$mesh"
expect_refused "a stream of zeros as a report" "/dev/zero: holds more than 256 MB: not a report of ffit" deform "$peak" --fit /dev/zero --scale height=2 --out "$work/never.off"
printf '0 0 0\r1 0 0\r0 1 0\r' >"$work/cr.xyz"
expect_refused "line ends of CR alone" "line 1 holds a carriage return: its lines end in '\\r' alone" distance "$work/cr.xyz" "$mesh"
# (the default budget, 10,000,000 samples a direction, takes long: a smaller one here)
timeout 60 "$ffit" distance "$good" "$good" --hausdorff-spacing 1e-300 --hausdorff-samples 100000 --json "$work/tiny-spacing.json" 2>/dev/null
[ $? -eq 0 ] && python3 -c "import json, sys; r = json.load(open(sys.argv[1])); assert r['hausdorff_spacing'] > 1e-6 and r['hausdorff_samples'] <= 2 * 10**5, r" "$work/tiny-spacing.json" \
  && pass || fail "--hausdorff-spacing 1e-300 does not end with the spacing the budget allows"
expect_refused "--hausdorff-samples 10" "--hausdorff-samples 10: expected a whole number from 1000 to 1000000000" distance "$good" "$good" --hausdorff-samples 10
"$ffit" extend "$tube" --template tube --start 17,0,0 --max-steps 20 --gate 1.7976931348623157e308 --plot "$work/huge-gate.svg" --json /dev/null 2>/dev/null
[ $? -eq 0 ] && ! grep -qi -e nan -e inf "$work/huge-gate.svg" && pass || fail "a gate of 1.8e308 puts NaN or Inf in the plot"
mkfifo "$work/stall.xyz"
sleep 30 <"$work/stall.xyz" &
sleeper=$!
"$ffit" sample "$good" --points 200000 --out "$work/stall.xyz" 2>/dev/null &
pid=$!
sleep 2
kill -TERM $pid
wait $pid
status=$?
kill $sleeper 2>/dev/null
[ $status -eq 130 ] && pass || fail "a write blocked on a pipe whose reader does not read does not stop on SIGTERM: $status"
"$ffit" >/dev/null 2>"$work/stderr"
[ $? -eq 2 ] && [ "$(wc -l <"$work/stderr")" -eq 1 ] && pass || fail "no command: not one line"
"$ffit" --help >/dev/full 2>/dev/null
[ $? -eq 1 ] && pass || fail "--help > /dev/full exits 0"

# 13. small ones
expect_refused "--types bump,bump" "--types 'bump,bump' names 'bump' twice" recognize "$peak" --types bump,bump
"$ffit" recognize "$work/plate-0-0.xyz" --mesh "$work/none.ply" --json /dev/null 2>"$work/stderr"
[ ! -e "$work/none.ply" ] && grep -q "no feature recognized, so no --mesh written" "$work/stderr" && pass || fail "recognize --mesh on none"
(ulimit -f 20; "$ffit" sample "$good" --points 100000 --out "$work/xfsz.xyz" 2>"$work/stderr"; echo $? >"$work/xfsz.status")
[ "$(cat "$work/xfsz.status")" -eq 1 ] && grep -q "writing failed (File too large)" "$work/stderr" && ! ls "$work" | grep -q "xfsz.xyz" && pass || fail "a write beyond ulimit -f: $(cat "$work/stderr")"

# --- round three: answers that were wrong and said nothing ---------------------------------------
# a bump plate with most of its points in a dense corner patch: the same bump, the patch thinned and said
python3 - "$work" <<'PY'
import math, random, sys
random.seed(8)
pts = []
for i in range(1600):
    x, y = random.uniform(-4, 4), random.uniform(-4, 4)
    r2 = (x / 2) ** 2 + (y / 1.5) ** 2
    pts.append("%.6f %.6f %.6f" % (x, y, 1.5 * (1 - r2) ** 3 if r2 < 1 else 0))
corner = ["%.6f %.6f 0" % (random.uniform(3.8, 4), random.uniform(3.8, 4)) for i in range(3000)]
open(sys.argv[1] + "/cluster.xyz", "w").write("\n".join(pts + corner) + "\n")
open(sys.argv[1] + "/no-cluster.xyz", "w").write("\n".join(pts) + "\n")
PY
"$ffit" recognize "$work/cluster.xyz" --json "$work/cluster.json" 2>"$work/stderr"
status=$?
python3 - "$work/cluster.json" <<'PY' && [ $status -eq 0 ] && grep -q "warning: points_left_out: .*thinned" "$work/stderr" && pass || fail "a dense cluster of most of the points erases the bump or says nothing: $status $(cat "$work/stderr")"
import json, sys
r = json.load(open(sys.argv[1]))
assert r["type"] == "bump", r["type"]
assert r["region"]["detached"] == 0 and r["region"]["thinned"] > 2500, r["region"]
p = [c for c in r["candidates"] if c["template"] == "bump"][0]
assert abs(p["params"]["height"] - 1.5) < 0.015, p["params"]
assert any(w["code"] == "points_left_out" for w in p["warnings"]), p["warnings"]
PY
"$ffit" recognize "$work/no-cluster.xyz" --json "$work/no-cluster.json" 2>"$work/stderr"
! grep -q points_left_out "$work/stderr" && grep -q '"thinned": 0' "$work/no-cluster.json" && pass || fail "points left out of a scan without a cluster"

# the paper's direction on a plain bump plate (a hole's disk closed into a slit threw there): every type answers
python3 - "$work" <<'PY'
import random, sys
r = random.Random(2)
pts = []
for i in range(1600):
    x, y = r.uniform(-4, 4), r.uniform(-4, 4)
    t2 = x * x + y * y
    pts.append("%.9g %.9g %.9g" % (x, y, (1.5 * (1 - t2) ** 3 if t2 < 1 else 0.0) + r.gauss(0, 0)))
open(sys.argv[1] + "/forward.xyz", "w").write("\n".join(pts) + "\n")
PY
"$ffit" recognize "$work/forward.xyz" --direction forward --json "$work/forward-rec.json" 2>"$work/stderr"
[ $? -eq 0 ] && grep -q '"type": "bump"' "$work/forward-rec.json" && pass || fail "recognize --direction forward on a bump plate: $(cat "$work/stderr")"
for t in bump ridge hole step; do
  "$ffit" fit "$work/forward.xyz" --template $t --direction forward --json "$work/forward-$t.json" 2>"$work/stderr"
  status=$?
  [ $status -le 1 ] && grep -q '"direction": "forward"' "$work/forward-$t.json" && pass || fail "fit --template $t --direction forward: exit $status: $(cat "$work/stderr")"
done

# phantom tracks: a start beside a ridge's foot follows the ridge or is refused; a ridge asked of a
# cylinder is refused; a tube from a sphere's middle is one step, stopped at the gate, saying why
python3 - "$work" <<'PY'
import math, random, sys
r = random.Random(3)
ridge, cyl, sph = [], [], []
for i in range(6000):
    x, y = r.uniform(-6, 6), r.uniform(-6, 6)
    t = y / 1.5
    ridge.append("%.6f %.6f %.6f" % (x, y, (0.5 * (1 - t * t) ** 3 if abs(t) < 1 else 0) + r.gauss(0, 0.01)))
    a, z = r.uniform(0, 2 * math.pi), r.uniform(-6, 6)
    cyl.append("%.6f %.6f %.6f" % (z, 2 * math.cos(a), 2 * math.sin(a)))
    v = [r.gauss(0, 1) for k in range(3)]
    n = math.sqrt(sum(c * c for c in v))
    sph.append("%.6f %.6f %.6f" % tuple(4 * c / n for c in v))
for name, pts in (("ridge", ridge), ("cyl", cyl), ("sph", sph)):
    open("%s/%s.xyz" % (sys.argv[1], name), "w").write("\n".join(pts) + "\n")
PY
"$ffit" extend "$work/ridge.xyz" --template ridge --start=-3,1,0.086 --json "$work/foot.json" 2>/dev/null
status=$?
if [ $status -eq 0 ]; then
  python3 - "$work/foot.json" <<'PY' && pass || fail "a start beside the ridge's foot tracks a phantom"
import json, sys
for s in json.load(open(sys.argv[1]))["steps"]:
    assert abs(s["center"][1]) < 0.15 and abs(abs(s["height"]) - 0.5) < 0.025 and abs(s["half_width"] - 1.5) < 0.075, s
PY
else
  [ $status -eq 2 ] && pass || fail "a start beside the ridge's foot: exit $status"
fi
expect_error "a ridge asked of a cylinder" "cyl.xyz: no ridge fits the data near the start point" extend "$work/cyl.xyz" --template ridge --start 3,1.414,1.414
"$ffit" extend "$work/sph.xyz" --template tube --start 0,0,0 --json "$work/sph.json" 2>"$work/stderr"
[ $? -eq 1 ] && grep -q "tracked 1 step only (stopped: gate / gate: .*lie on its wall" "$work/stderr" && pass || fail "a tube from a sphere's middle: $(cat "$work/stderr")"

# edits do what they say or are refused: the main job's step lowered to half, refitted inside its patch's
# fall-off bands; its sharp edge's half-width (no width the data measured) refused; the far level moves
"$ffit" fit "$data/cgal/cube.pwn" --template step --roi box:-0.12,0.21,0.25,0.12,0.31,0.45 --json "$work/cube-step.json" 2>/dev/null
"$ffit" deform "$data/cgal/cube.pwn" --fit "$work/cube-step.json" --scale height=0.5 --out "$work/cube-half.xyz" --json "$work/cube-half-deform.json" 2>/dev/null
"$ffit" fit "$work/cube-half.xyz" --template step --roi box:-0.08,0.225,0.2,0.08,0.29,0.5 --json "$work/cube-half.json" 2>/dev/null
python3 - "$work/cube-step.json" "$work/cube-half.json" <<'PY' && pass || fail "deform --scale height=0.5 of the cube's step does not halve it"
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
assert b["found"] and abs(b["params"]["height"] / (0.5 * a["params"]["height"]) - 1) < 0.01, (a["params"]["height"], b["params"]["height"])
PY
expect_error "deform: a sharp step's half-width" "--scale half_width=2: the step's half_width" deform "$data/cgal/cube.pwn" --fit "$work/cube-step.json" --scale half_width=2 --out "$work/never.xyz"
# "moved" is moved beyond the data's precision: a wave of amplitude 0 moves nothing; at 1e250 a factor of 1 nothing, of 2 the bump
"$ffit" deform "$tube" --fit "$work/tube.json" --wave 0,10 --out "$work/wave0.off" --json "$work/wave0.json" 2>/dev/null
grep -q '"moved": 0,' "$work/wave0.json" && pass || fail "a wave of amplitude 0 moves points: $(grep moved "$work/wave0.json")"
python3 - "$work" <<'PY'
import random, sys
r = random.Random(6)
pts = []
for i in range(3000):
    x, y = r.uniform(-8, 8), r.uniform(-8, 8)
    t2 = (x * x + y * y) / 9
    pts.append("%.9g %.9g %.9g" % (x * 1e250, y * 1e250, ((1.5 * (1 - t2) ** 3 if t2 < 1 else 0) + r.gauss(0, 0.01)) * 1e250))
open(sys.argv[1] + "/huge-bump.xyz", "w").write("\n".join(pts) + "\n")
PY
"$ffit" fit "$work/huge-bump.xyz" --template bump --json "$work/huge-bump.json" 2>/dev/null
"$ffit" deform "$work/huge-bump.xyz" --fit "$work/huge-bump.json" --scale height=1 --out "$work/huge1.xyz" --json "$work/huge1.json" 2>/dev/null
"$ffit" deform "$work/huge-bump.xyz" --fit "$work/huge-bump.json" --scale height=2 --out "$work/huge2.xyz" --json "$work/huge2.json" 2>/dev/null
python3 - "$work/huge1.json" "$work/huge2.json" <<'PY' && pass || fail "round-off at 1e250 counts as moved"
import json, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
assert a["moved"] == 0 and 300 < b["moved"] < 1500, (a["moved"], b["moved"])
PY
# a long track's report: linear in its steps, bounded, and stopped at once
python3 - "$work" <<'PY'
import json, math, random, sys
for n, points in ((20000, 20000), (250000, 100)):
    r = random.Random(3)
    with open("%s/long%d.xyz" % (sys.argv[1], n), "w") as f:
        for i in range(points):
            x, t = r.uniform(0, n - 1), r.uniform(0, 2 * math.pi)
            f.write("%.9g %.9g %.9g\n" % (x, math.cos(t), math.sin(t)))
    steps = [{"index": i, "center": [float(i), 0.0, 0.0], "axis": [1.0, 0.0, 0.0], "radius_u": 1.0, "radius_v": 1.0, "radius": 1.0,
              "section_axis": [0.0, 0.0, 1.0]} for i in range(n)]
    json.dump({"template": "tube", "steps": steps, "step": 1.0, "closed": False, "stopped_because": "max_steps"}, open("%s/long%d.json" % (sys.argv[1], n), "w"))
PY
timeout 60 "$ffit" deform "$work/long20000.xyz" --fit "$work/long20000.json" --allow-other-input --scale radius=1.5 --out "$work/long.xyz" --json /dev/null 2>/dev/null
[ $? -eq 0 ] && pass || fail "deform along a track of 20,000 steps did not finish in 60 s"
expect_refused "a report of more steps than a track holds" "long250000.json: holds 250000 steps, more than a track of ffit holds" deform "$work/long250000.xyz" --fit "$work/long250000.json" --allow-other-input --scale radius=1.5 --out "$work/never.xyz"
if full; then
  for signal in INT TERM; do
    "$ffit" sample "$tube" --points 10000000 --out "$work/ten-million.xyz" 2>/dev/null &
    pid=$!
    sleep 1
    kill -$signal $pid
    start=$(date +%s%N)
    wait $pid
    status=$?
    took=$(( ($(date +%s%N) - start) / 1000000 ))
    [ $status -eq 130 ] && [ $took -lt 1000 ] && [ ! -e "$work/ten-million.xyz" ] && pass || fail "SIGTERM stops sample of 10,000,000 points within a second: exit $status after $took ms"
  done
fi

# smaller ones: faces in a form ffit does not read are refused, not read past; NaN normals refused in
# PLY as in XYZ; colours as fractions read past (not taken for normals), columns that are neither refused
printf 'ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n0\n' >"$work/scalar-face.ply"
expect_refused "a PLY's faces as a single index" "scalar-face.ply: PLY header: 'vertex_indices' of element 'face' is a single int, not a list" distance "$work/scalar-face.ply" "$good"
printf 'ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nelement tristrips 1\nproperty list int int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n1 1 0\n4 0 1 2 3\n' >"$work/strips.ply"
expect_refused "a PLY's triangle strips" "strips.ply: PLY header: element 'tristrips' holds vertex indices (triangle strips)" distance "$work/strips.ply" "$good"
printf 'ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nproperty float nx\nproperty float ny\nproperty float nz\nend_header\n0 0 0 0 0 1\n1 0 0 nan 0 1\n0 1 0 0 0 1\n' >"$work/nan-normal.ply"
expect_refused "a NaN normal in a PLY" "nan-normal.ply: vertex 1 has a non-finite normal (NaN or Inf)" distance "$work/nan-normal.ply" "$good"
python3 - "$work" <<'PY'
import random, sys
r = random.Random(12)
plain, coloured, mixed = [], [], []
for i in range(2000):
    x, y = r.uniform(-6, 6), r.uniform(-6, 6)
    t2 = (x * x + y * y) / 6.25
    z = -(1 - t2) ** 3 if t2 < 1 else 0.0  # a dent
    plain.append("%.6f %.6f %.6f" % (x, y, z))
    coloured.append(plain[-1] + " %.3f %.3f %.3f" % (r.random(), r.random(), r.random()))
    mixed.append(plain[-1] + " %.3f %.3f %.3f" % (3 * r.random(), r.random(), r.random()))
for name, rows in (("dent", plain), ("dent-colours", coloured), ("dent-mixed", mixed)):
    open("%s/%s.xyz" % (sys.argv[1], name), "w").write("\n".join(rows) + "\n")
PY
"$ffit" fit "$work/dent.xyz" --template bump --json "$work/dent.json" 2>/dev/null
"$ffit" fit "$work/dent-colours.xyz" --template bump --json "$work/dent-colours.json" 2>/dev/null
python3 - "$work/dent.json" "$work/dent-colours.json" <<'PY' && pass || fail "colours as fractions 0-1 are read as normals"
import json, sys
a, b = (json.load(open(p))["params"] for p in sys.argv[1:3])
assert a == b, (a, b)
PY
expect_refused "columns 4-6 neither normals nor colours" "dent-mixed.xyz: its columns 4 to 6 are neither normals" fit "$work/dent-mixed.xyz" --template bump
# a report of 2 GB is refused from its size, before it is read (not read through first)
truncate -s 2G "$work/huge.json"
start=$(date +%s%N)
expect_refused "a 2 GB --fit" "huge.json: holds 2048 MB, more than 256 MB: not a report of ffit" deform "$work/dent.xyz" --fit "$work/huge.json" --scale height=2 --out "$work/never.xyz"
[ $(( ($(date +%s%N) - start) / 1000000 )) -lt 1000 ] && pass || fail "a 2 GB --fit took more than a second to refuse"
rm -f "$work/huge.json"
# an output that cannot be replaced, refused before any work (where the file system takes chattr)
printf 'old' >"$work/locked.json"
if chattr +i "$work/locked.json" 2>/dev/null; then
  expect_refused "an immutable output" "cannot be replaced (it is immutable or append-only" fit "$work/dent.xyz" --template bump --json "$work/locked.json"
  chattr -i "$work/locked.json"
fi
# a file whose name begins with '-': after '--', and the flags before it; a hint where it is taken for a flag
cp "$work/dent.xyz" "$work/-dent.xyz"
ffit_path=$(cd "$(dirname "$ffit")" && pwd)/$(basename "$ffit")
(cd "$work" && "$ffit_path" fit --template bump --json "$work/minus.json" -- -dent.xyz 2>/dev/null) && [ -s "$work/minus.json" ] && pass || fail "a file named -dent.xyz after --"
(cd "$work" && "$ffit_path" fit -- -dent.xyz --template bump >/dev/null 2>"$work/stderr")
[ $? -eq 2 ] && grep -q "'--template' comes after '--', where every word is a file name: give the flags before '--'" "$work/stderr" && pass || fail "a flag after --: $(cat "$work/stderr")"
(cd "$work" && "$ffit_path" fit -dent.xyz --template bump >/dev/null 2>"$work/stderr")
[ $? -eq 2 ] && grep -q "write './-dent.xyz' or give it last, after '--'" "$work/stderr" && pass || fail "a file taken for a flag: $(cat "$work/stderr")"
# coordinates beyond 1e100 named as the flag or input they came from; data at 1e-310 recognized as at 1
expect_refused "a start at 1e150" "--start 1e150,0,0: the start point lies 1e+150 from the bounding box of INPUT" extend "$tube" --template tube --start 1e150,0,0
expect_refused "a step of 1e308" "--step 1e+308: longer than ten times the extent of INPUT's points" extend "$tube" --template tube --start 17,0,0 --step 1e308
python3 - "$work" <<'PY'
import sys
rows = [l.split() for l in open(sys.argv[1] + "/dent.xyz")]
open(sys.argv[1] + "/dent-tiny.xyz", "w").write("".join("%.9g %.9g %.9g\n" % tuple(float(v) * 1e-310 for v in r) for r in rows))
PY
for t in 1 2; do "$ffit" recognize "$work/dent-tiny.xyz" --threads $t --json "$work/tiny$t.json" 2>"$work/stderr" || fail "recognize of data at 1e-310 ($t threads): $(cat "$work/stderr")"; done
python3 - "$work/dent.json" "$work/tiny1.json" "$work/tiny2.json" <<'PY' && pass || fail "data at 1e-310 is not recognized as at 1"
import json, sys
a = json.load(open(sys.argv[1]))["params"]
for p in sys.argv[2:]:
    r = json.load(open(p))
    b = [c for c in r["candidates"] if c["template"] == "bump"][0]["params"]
    assert r["type"] == "bump" and abs(b["height"] / 1e-310 - a["height"]) < 1e-3 * abs(a["height"]), (b["height"], a["height"])
PY

# --- detect: every feature of a whole scan -----------------------------------------------------
# the bundled plate (tests/test_detect.cpp's sample): a bump at (-7.0069, 3.7733), a cavity at
# (6.6504, 8.0808) (height 0.5806 against its normal turned over, radii 1.4514 and 1.0045) and a
# hole at (5.2996, -5.9735) (radii 2.4275 and 2.2172), 20,163 points
plate="$data/samples/detect-plate.ply"
"$ffit" detect "$plate" --json "$work/detect.json" --labels "$work/labels.ply" --mesh "$work/detect-mesh.ply" 2>"$work/stderr"
[ $? -eq 0 ] && pass || fail "detect on the bundled plate failed: $(cat "$work/stderr")"
grep -q "^detected: 3 features" "$work/stderr" && pass || fail "detect does not say it found 3 features: $(tail -5 "$work/stderr")"
grep -q "^detect: candidate 1 of" "$work/stderr" && pass || fail "detect shows no progress on stderr"
python3 - "$work/detect.json" "$work/labels.ply" "$work/detect-mesh.ply" <<'PY' && pass || fail "detect's report, labels or meshes are not the plate's three features"
import json, struct, sys
r = json.load(open(sys.argv[1]))
for key in ("features", "unexplained", "time_s", "candidates", "input"):
    assert key in r, key
f = r["features"]
assert sorted(x["type"] for x in f) == ["bump", "bump", "hole"], [x["type"] for x in f]
for x in f:
    for key in ("id", "type", "params", "sigma", "support", "standard_errors", "warnings", "region", "base", "margin"):
        assert key in x, key
    assert x["region"].startswith("sphere:")
truth = {(-7.0069, 3.7733): ("bump", 0.4546, 1.1366), (6.6504, 8.0808): ("bump", 0.5806, 1.4514),
         (5.2996, -5.9735): ("hole", None, 2.4275)}
for (cx, cy), (kind, height, radius) in truth.items():
    near = [x for x in f if abs(x["params"]["center"][0] - cx) < 0.1 and abs(x["params"]["center"][1] - cy) < 0.1]
    assert len(near) == 1 and near[0]["type"] == kind, (cx, cy, near)
    p = near[0]["params"]
    assert abs(p["radius_u"] - radius) < 0.05 * radius, (p["radius_u"], radius)
    if height is not None:
        assert abs(abs(p["height"]) - height) < 0.05 * height, (p["height"], height)
# the labels: every input point, an int property `feature`, as many on features as the report says
head = open(sys.argv[2], "rb").read(2000).split(b"end_header\n")[0].decode()
assert "element vertex 20163" in head and "property int feature" in head, head
data = open(sys.argv[2], "rb").read()
body = data[data.index(b"end_header\n") + len(b"end_header\n"):]
labels = [struct.unpack_from("<i", body, 24 + 28 * i)[0] for i in range(20163)]
assert sum(1 for l in labels if l >= 0) == r["labelled_points"] and set(labels) <= {-1, 0, 1, 2}, r["labelled_points"]
mesh = open(sys.argv[3], "rb").read(2000).split(b"end_header\n")[0].decode()
assert "property double feature" in mesh and "property double part" in mesh and "element face" in mesh, mesh
PY
if full; then
  for t in 1 2; do "$ffit" detect "$plate" --threads $t --quiet --json "$work/detect$t.json" 2>/dev/null; done
  cmp -s <(grep -v time_s "$work/detect1.json") <(grep -v time_s "$work/detect2.json") && pass || fail "detect answers differently on 1 and 2 threads"
fi
# the same plate at 1e-300 and moved 1e7 away: the same features, scaled and moved
python3 - "$plate" "$work" <<'PY'
import struct, sys
data = open(sys.argv[1], "rb").read()
at = data.index(b"end_header\n") + len(b"end_header\n")
pts = [struct.unpack_from("<3d", data, at + 24 * k) for k in range(20163)]
open(sys.argv[2] + "/plate-tiny.xyz", "w").write("".join("%.17g %.17g %.17g\n" % tuple(x * 1e-300 for x in p) for p in pts))
open(sys.argv[2] + "/plate-far.xyz", "w").write("".join("%.17g %.17g %.17g\n" % (p[0] + 1e7, p[1] - 1e7, p[2] + 5e6) for p in pts))
PY
for v in tiny far; do "$ffit" detect "$work/plate-$v.xyz" --quiet --json "$work/detect-$v.json" 2>"$work/stderr" || fail "detect of the plate ($v): $(cat "$work/stderr")"; done
python3 - "$work/detect.json" "$work/detect-tiny.json" "$work/detect-far.json" <<'PY' && pass || fail "detect answers differently on the plate at 1e-300 or 1e7 away"
import json, sys
a, tiny, far = (json.load(open(p))["features"] for p in sys.argv[1:])
assert [f["type"] for f in a] == [f["type"] for f in tiny] == [f["type"] for f in far]
for f, t, g in zip(a, tiny, far):
    assert f["labelled"] == t["labelled"] == g["labelled"], (f["labelled"], t["labelled"], g["labelled"])
    c, ct, cg = f["params"]["center"], t["params"]["center"], g["params"]["center"]
    assert all(abs(ct[k] / 1e-300 - c[k]) < 1e-3 for k in range(3)), (c, ct)
    assert all(abs(cg[k] - o - c[k]) < 1e-3 for k, o in zip(range(3), (1e7, -1e7, 5e6))), (c, cg)
    assert abs(t["params"]["radius_u"] / 1e-300 - f["params"]["radius_u"]) < 1e-3 * f["params"]["radius_u"]
PY
# Ctrl-C during a detection: it stops (status 130, one line, nothing written) or, sent late, the run
# completes with every output there
delay=0.5
full || delay=3
rm -f "$work"/dstop.*
"$ffit" detect "$plate" --json "$work/dstop.json" --labels "$work/dstop.ply" 2>"$work/dstop.err" &
pid=$!
sleep $delay
kill -INT $pid 2>/dev/null
wait $pid
status=$?
left=$(ls "$work" | grep '^dstop\.' | grep -v '^dstop.err$' | tr '\n' ' ')
if [ $status -eq 130 ]; then
  [ "$(tail -1 "$work/dstop.err")" = "ffit detect: interrupted; no output written" ] && [ -z "$left" ] && pass \
    || fail "Ctrl-C of a detection: $(tail -1 "$work/dstop.err"), left $left"
elif [ $status -eq 0 ]; then
  [ "$left" = "dstop.json dstop.ply " ] && pass || fail "a detection that completed after a late Ctrl-C wrote $left"
else
  fail "Ctrl-C of a detection: status $status, $(tail -1 "$work/dstop.err")"
fi
expect_error "detect: labels not PLY" "--labels $work/labels.xyz: the labels are written as PLY" detect "$plate" --labels "$work/labels.xyz"
expect_error "detect: no such file" "$work/none.ply" detect "$work/none.ply"
expect_error "detect: no candidates allowed" "--max-candidates" detect "$plate" --max-candidates 0
expect_error "detect: a tube type" "tubes are not fitted in a region" detect "$plate" --types bump,tube
[ ! -e "$work/labels.xyz" ] && pass || fail "a refused detect wrote its labels"

"$ffit" frobnicate >/dev/null 2>&1
[ $? -eq 2 ] && pass || fail "an unknown command does not exit with 2"

echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
