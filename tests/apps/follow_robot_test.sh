#!/usr/bin/env bash
# follow_robot --dry-run end to end: a rendered video of a walker as the camera, the detector,
# FlowTrack++, the servo law and the Dynamixel drivers on an emulated bus, for 5 s.
set -euo pipefail
bin_dir="$1"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
"$bin_dir/follow_sim" --scenario line --sensor vision --duration 6 --video "$out/camera.avi" \
  --out "$out/render" --no-plots > /dev/null || fail "could not render the input video"
"$bin_dir/follow_robot" --input "$out/camera.avi" --robot default --dry-run --duration 5 \
  --video "$out/robot/overlay.avi" --out "$out/robot" > "$out/robot.txt" || fail "follow_robot failed"
for f in trace.csv frames.csv control.csv summary.json; do [ -s "$out/robot/$f" ] || fail "missing $f"; done
# The threaded pipeline's figures: every stage's rate, capture to command, perception rate.
python3 - "$out/robot/summary.json" "$out/robot/frames.csv" <<'PY' || fail "summary.json / frames.csv figures"
import csv, json, sys
s = json.load(open(sys.argv[1]))
for stage in ("control", "capture", "perception", "bus"):
    assert s[stage]["cycles"] > 0, stage
assert abs(s["control"]["nominal_period_ms"] - 25.0) < 1e-9
assert s["perception_rate_hz"] > 0 and s["frames_perceived"] > 10
assert 0 < s["capture_to_command_ms_p50"] <= s["capture_to_command_ms_p99"]
rows = list(csv.DictReader(open(sys.argv[2])))
assert len(rows) == s["frames_perceived"]
lat = [float(r["capture_to_command_ms"]) for r in rows if r["capture_to_command_ms"]]
assert lat and all(x > 0 for x in lat)
# capture < perception start < end < the first command using the box
r = next(r for r in rows if r["first_command_t_s"])
assert float(r["capture_t_s"]) <= float(r["perceive_start_t_s"]) <= float(r["perceive_end_t_s"]) <= float(r["first_command_t_s"])
PY
[ -s "$out/robot/overlay.avi" ] || fail "no overlay video (in the --out folder the run made)"
head -1 "$out/robot/trace.csv" | grep -q "^t,u_px,v_px,v2_px,h_px" || fail "trace.csv is not the simulator's format"
rows=$(($(wc -l < "$out/robot/trace.csv") - 1))
[ "$rows" -ge 20 ] || fail "only $rows control steps in 5 s"
# The detector started the track, and the controller then drove the base after the walker.
valid=$(awk -F, 'NR > 1 && $12 == 1' "$out/robot/trace.csv" | wc -l)
[ "$valid" -ge $((rows / 2)) ] || fail "the person was tracked in only $valid of $rows steps"
awk -F, 'NR > 1 && $14 > 0.1 {found = 1} END {exit !found}' "$out/robot/trace.csv" \
  || fail "the base never drove forward"
awk -F, 'NR > 1 && ($14 > 0.8001 || $14 < -0.8001) {bad = 1} END {exit bad}' "$out/robot/trace.csv" \
  || fail "a speed command beyond the limit"
grep -q '"stopped_by_signal": false' "$out/robot/summary.json" || fail "summary.json"
grep -q '"version": "pantilt_follow [0-9.]* (git ' "$out/robot/summary.json" || fail "summary.json lacks the version"
grep -q '"final_stop_sent": true' "$out/robot/summary.json" || fail "the final stop of a healthy run not confirmed"
# A bus that vanishes mid-run: the final stop cannot reach it, and the program says so (exit 1).
# The emulator is killed once the run is under way (control.csv growing under its temporary
# name; it is renamed when the run ends), not after a fixed
# time: on a loaded host the start-up alone can take longer than any fixed time.
"$bin_dir/dxl_bus_emulator" --ids 1,2 --wheel-ids 3,4 --link "$out/dxl" --duration 60 \
  > "$out/emulator.log" 2>&1 &
emulator=$!
for _ in $(seq 100); do [ -e "$out/dxl" ] && break; sleep 0.05; done
"$bin_dir/follow_robot" --input "$out/camera.avi" --robot default --port "$out/dxl" --duration 5 \
  --out "$out/lost" > /dev/null 2> "$out/lost.err" &
lost_run=$!
for _ in $(seq 600); do
  [ -f "$out/lost/.control.csv.tmp" ] && [ "$(wc -l < "$out/lost/.control.csv.tmp")" -gt 20 ] && break
  sleep 0.05
done
kill -KILL "$emulator" 2>/dev/null || true
wait "$emulator" 2>/dev/null || true
if wait "$lost_run"; then
  fail "follow_robot exited 0 although its final stop never reached the bus"
fi
grep -q "final stop did not reach the bus" "$out/lost.err" || fail "no report of the lost final stop: $(cat "$out/lost.err")"
grep -q '"final_stop_sent": false' "$out/lost/summary.json" || fail "summary.json does not record the lost stop"
grep -q "bring-up: head at the start pose" "$out/lost.err" || fail "no bring-up on --port: $(cat "$out/lost.err")"
# SIGINT: a clean stop, whenever it comes (here once 10 steps have run).
"$bin_dir/follow_robot" --input "$out/camera.avi" --robot default --dry-run \
  --out "$out/interrupted" > /dev/null 2>&1 &
robot=$!
for _ in $(seq 400); do
  [ -f "$out/interrupted/.control.csv.tmp" ] && [ "$(wc -l < "$out/interrupted/.control.csv.tmp")" -gt 10 ] && break
  sleep 0.05
done
kill -INT "$robot"
wait "$robot" || fail "follow_robot did not exit cleanly on SIGINT"
grep -q '"stopped_by_signal": true' "$out/interrupted/summary.json" || fail "SIGINT not recorded"
echo "follow_robot dry run: all checks passed"
