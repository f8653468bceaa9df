#!/usr/bin/env bash
# follow_compare end to end: a 2 x 2 x 2 matrix, its outputs, and thread-count independence.
set -euo pipefail
bin="$1"
variant="$2"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

args=(--controllers servo --variant "$variant" --scenarios static,line --seeds 1,2
      --set duration_s=4 --no-progress)
"$bin" "${args[@]}" --jobs 1 --out "$out/j1" > "$out/j1.stdout"
"$bin" "${args[@]}" --jobs 2 --out "$out/j2" --no-plots > /dev/null

rows=$(($(wc -l < "$out/j1/results.csv") - 1))
[ "$rows" -eq 8 ] || fail "expected 8 runs in results.csv, got $rows"
head -1 "$out/j1/results.csv" | grep -q "scenario,controller,seed,settle_s,rms_e_u_px" \
  || fail "results.csv header"
grep -q "^static,servo-K2,2," "$out/j1/results.csv" || fail "variant row missing"
cmp -s "$out/j1/results.csv" "$out/j2/results.csv" || fail "results differ with --jobs 1 and 2"
cmp -s "$out/j1/report.md" "$out/j2/report.md" || fail "report differs with --jobs 1 and 2"
cmp -s "$out/j1/report.md" "$out/j1.stdout" || fail "stdout is not the report"
grep -q "### static" "$out/j1/report.md" || fail "report lacks the static table"
grep -q '\*\*' "$out/j1/report.md" || fail "report marks no best value"
# Following a walker, the doubled gains lag less: the K2 variant must win RMS e_u on line.
line=$(sed -n '/### line/,$p' "$out/j1/report.md" | grep "^| servo-K2 |")
echo "$line" | awk -F'|' '{print $3}' | grep -q '\*\*' || fail "servo-K2 should have the best RMS e_u on line: $line"
for png in static line; do [ -s "$out/j1/$png.png" ] || fail "missing $png.png"; done
# An unknown scenario is refused before any run starts (it used to surface as failed runs).
rc=0
"$bin" --controllers servo --scenarios static,no-such-scenario --set duration_s=1 --no-progress \
  --no-plots --out "$out/partial" > /dev/null 2>"$out/partial.err" || rc=$?
[ "$rc" -eq 1 ] || fail "an unknown scenario should exit 1 before any run, got $rc"
grep -q "no-such-scenario" "$out/partial.err" || fail "the error does not name the scenario"
[ ! -e "$out/partial" ] || fail "a refused comparison left $out/partial behind"
# A scenario given by path is filed under its name, not under the path.
"$bin" --controllers servo --scenarios "$(dirname "$2")/../../../sim/scenarios/static.yaml" \
  --duration 1 --no-progress --no-plots --out "$out/bypath" > /dev/null 2>&1 \
  || fail "a scenario given by absolute path failed"
[ -s "$out/bypath/runs/static/servo/seed1/summary.json" ] || fail "run by path not under runs/static"
echo "follow_compare end-to-end: all checks passed"
