#!/usr/bin/env bash
# The README's rendered-camera example (also follow_robot's example input): the line walker stays
# inside the rendered room, the tracker keeps them for the whole 20 s, and `visible` agrees.
# Before world.room fitted the walk, the walker went through the wall at 15 s: 194 lost steps
# while the console said "visible 100 %".
set -euo pipefail
bin="$1"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

"$bin" --scenario line --sensor vision --video "$out/line/view.avi" --out "$out/line" --no-plots \
  > "$out/stdout.txt"
[ -s "$out/line/view.avi" ] || fail "no video written"
/usr/bin/python3 - "$out/line" <<'PY' || fail "the tracker lost the line walker"
import csv, json, sys
run = sys.argv[1]
m = json.load(open(run + "/summary.json"))["metrics"]
rows = list(csv.DictReader(open(run + "/trace.csv")))
invalid = [float(r["t"]) for r in rows if r["valid"] == "0"]
print("lost_steps", m["lost_steps"], "visible", m["visible_fraction"], "invalid", len(invalid))
# The detector's start rule needs 3 stable frames; after that the box must never go.
assert len(rows) == 800, len(rows)
assert m["visible_fraction"] == 1.0, m["visible_fraction"]
assert all(t < 0.5 for t in invalid), invalid[:10]
assert m["lost_steps"] <= 10, m["lost_steps"]
PY
echo "README line vision example: the track holds"
