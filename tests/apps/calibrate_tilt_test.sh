#!/usr/bin/env bash
# The README's tilt calibration, as a user runs it: follow_sim records a standing 1.7 m person
# seen by a camera pitched 0.01 rad against its encoder, calibrate_tilt finds the pitch from the
# trace; a walker's trace and a trace that is not one are refused (exit 1, nothing on stdout).
set -euo pipefail
bin="$1"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
cam=(camera.width_px=1920 camera.height_px=1080 camera.fx_px=1000 camera.fy_px=1000
     camera.cx_px=960 camera.cy_px=540)
"$bin/follow_sim" --scenario static --duration 10 --no-plots --out "$out/cal" --set "${cam[@]}" \
  target.H_px=300 person.height_m=1.7 sensor.model=noisy sensor.noise_px=3 sensor.latency_s=0.05 \
  world.tilt_zero_error_rad=0.01 > /dev/null 2>&1 || fail "follow_sim failed"
"$bin/calibrate_tilt" --trace "$out/cal/trace.csv" --person-height-m 1.7 --box-latency-s 0.05 \
  --set "${cam[@]}" > "$out/cal.json" || fail "calibration refused: $(cat "$out/cal.json")"
/usr/bin/python3 - "$out/cal.json" <<'PY' || fail "unexpected result: $(cat "$out/cal.json")"
import json, sys
r = json.load(open(sys.argv[1]))
assert abs(r["tilt_zero_rad"] - 0.01) < 2 * r["tilt_zero_std_rad"], r
assert 0 < r["tilt_zero_std_rad"] < 0.003, r
assert 2.5 < r["pixel_std_px"] < 3.5, r
assert "controller.estimation.tilt_zero_rad=" in r["set"], r
PY
"$bin/follow_sim" --scenario line --duration 10 --no-plots --out "$out/walk" > /dev/null 2>&1 \
  || fail "follow_sim (line) failed"
if "$bin/calibrate_tilt" --trace "$out/walk/trace.csv" --person-height-m 1.8 > "$out/walk.json" \
     2> "$out/walk.err"; then
  fail "a walker's trace gave a tilt zero: $(cat "$out/walk.json")"
fi
[ ! -s "$out/walk.json" ] || fail "a refused calibration printed a result"
grep -q "did they move" "$out/walk.err" || fail "no reason given: $(cat "$out/walk.err")"
printf 'a,b\n1,2\n' > "$out/not-a-trace.csv"
if "$bin/calibrate_tilt" --trace "$out/not-a-trace.csv" --person-height-m 1.7 2> "$out/bad.err"; then
  fail "a file that is not a trace was accepted"
fi
grep -q "no column 't'" "$out/bad.err" || fail "unexpected error: $(cat "$out/bad.err")"
echo "calibrate_tilt: the pitch found from the README's run, a walker and a non-trace refused"
