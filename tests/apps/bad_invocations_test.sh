#!/usr/bin/env bash
# Bad invocations of every program, one row each: the exit code, a pattern the first line of
# stderr must match (it names the flag, file:line or key to blame), and the output the refused
# run must not leave behind. Every row of the first table fails before any simulation starts;
# the staging rows below run a few simulated seconds at most, so the whole script takes seconds.
# (--help of every program: help_test.sh.) Exit codes: 1 = the program's own error; 105 = a
# flag's value is refused (CLI11 ValidationError); 106 = a required flag is missing; 108 = two
# flags exclude each other.
set -uo pipefail
bin="$1"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
failures=0

# expect NAME RC PATTERN LEFTOVER -- COMMAND...: LEFTOVER ("-" for none) must not exist after.
expect() {
  local name="$1" rc_want="$2" pattern="$3" leftover="$4"
  shift 5
  local rc=0
  "$@" > "$tmp/stdout" 2> "$tmp/stderr" < /dev/null || rc=$?
  local first
  first="$(head -n 1 "$tmp/stderr")"
  if [ "$rc" != "$rc_want" ]; then
    echo "FAIL $name: exit $rc, expected $rc_want; stderr: $first" >&2
    failures=$((failures + 1))
  elif ! grep -Eq -- "$pattern" <<< "$first"; then
    echo "FAIL $name: first stderr line does not match /$pattern/: $first" >&2
    failures=$((failures + 1))
  elif [ "$leftover" != "-" ] && [ -e "$leftover" ]; then
    echo "FAIL $name: left $leftover behind" >&2
    failures=$((failures + 1))
  fi
}

# Inputs the rows need.
printf 'controller: servo\nset:\n  controller.servo.K9: 2\n' > "$tmp/bad-key.yaml"
printf 'controller: servo\nset:\n  controller.servo.K1: 2\n  controller.servo.K1: 3\n' > "$tmp/dup-variant.yaml"
printf 'name: dup\nduration_s: 1\nperson: {height_m: 1.7}\nduration_s: 2\n' > "$tmp/dup.yaml"
printf 'name: limits\nduration_s: 1\nrobot:\n  pan: {min_rad: 1, max_rad: -1}\n' > "$tmp/limits.yaml"
printf 'controller: servo\nscenarios: [static]\nparameters:\n  controller.servo.K9: {values: [1, 2]}\n' \
  > "$tmp/spec-unknown.yaml"
printf 'controller: pid\nscenarios: [static]\nparameters:\n  controller.servo.K1: {values: [1, 2]}\n' \
  > "$tmp/spec-pid.yaml"
printf 'controller: servo\nscenarios: [static]\nparameters:\n  controller.servo.K1: {min: 0.1, max: 9, steps: 100000}\n  controller.servo.K2: {min: 0.1, max: 9, steps: 100000}\n' \
  > "$tmp/spec-huge.yaml"
printf 'controller: servo\nscenarios: [static]\nparameters:\n  controller.servo.K1: {values: [1, 2]}\n' \
  > "$tmp/spec.yaml"
mkdir -p "$tmp/a-folder"
o="$tmp/out"

sim="$bin/follow_sim"
# --- follow_sim: config errors name file:line:key, or (--set) for an override ---
expect set-not-a-number 1 "\(--set\): key 'person.height_m': expected a finite number" "$o" -- \
  "$sim" --scenario static --set person.height_m=abc --out "$o" --no-plots
expect variant-unknown-key 1 "bad-key.yaml:3 \(set\): unknown key 'controller.servo.K9'" "$o" -- \
  "$sim" --scenario static --variant "$tmp/bad-key.yaml" --out "$o" --no-plots
expect variant-duplicate-key 1 "dup-variant.yaml:4: key 'set.controller.servo.K1' is given twice" "$o" -- \
  "$sim" --scenario static --variant "$tmp/dup-variant.yaml" --out "$o" --no-plots
expect duplicate-key 1 "dup.yaml:4: key 'duration_s' is given twice \(first at line 2\)" "$o" -- \
  "$sim" --scenario "$tmp/dup.yaml" --out "$o" --no-plots
expect pan-limits-crossed 1 "limits.yaml:4: key 'robot.pan.(min|max)_rad': .*min position must be below max" "$o" -- \
  "$sim" --scenario "$tmp/limits.yaml" --out "$o" --no-plots
expect trajectory-blames-its-key 1 "\(--set\): key 'person.trajectory.speed_mps': speed_mps must be >= 0" "$o" -- \
  "$sim" --scenario line --set person.trajectory.speed_mps=-1 --out "$o" --no-plots
expect scenario-is-a-folder 1 "a-folder' is a folder" "$o" -- \
  "$sim" --scenario "$tmp/a-folder" --out "$o" --no-plots
expect unknown-controller 105 "^--controller: .*pid" "$o" -- \
  "$sim" --scenario static --controller pid --out "$o" --no-plots
expect duration-nan 105 "^--duration: 'nan' is not a finite number" "$o" -- \
  "$sim" --scenario static --duration nan --out "$o" --no-plots
expect duration-negative 105 "^--duration: must be positive, got -1" "$o" -- \
  "$sim" --scenario static --duration -1 --out "$o" --no-plots
expect seed-overflow 105 "^--seed: '99999999999999999999' is not a whole number" "$o" -- \
  "$sim" --scenario static --seed 99999999999999999999 --out "$o" --no-plots
expect seed-negative 105 "^--seed: '-1' is not a whole number 0 .. 2\^63-1$" "$o" -- \
  "$sim" --scenario static --seed -1 --out "$o" --no-plots
expect physics-too-fast 1 "key 'rates.physics_hz': 1e\+09 Hz for 15 s would make 1.5e\+10 physics steps" "$o" -- \
  "$sim" --scenario static --set rates.physics_hz=1e9 --out "$o" --no-plots
expect duration-too-long 1 "key 'duration_s': a run of 1e\+12 s at 40 Hz would make 4e\+13 control steps" "$o" -- \
  "$sim" --scenario static --set duration_s=1e12 --out "$o" --no-plots
expect video-without-vision 1 "--video records the vision sensor's camera view" "$o" -- \
  "$sim" --scenario static --video "$tmp/v.avi" --out "$o" --no-plots
expect solver-with-servo 1 "--solver picks the backend of --controller mpc" "$o" -- \
  "$sim" --scenario static --solver ipopt --out "$o" --no-plots
expect port-without-dynamixel 1 "--port and --baud apply to --drivers dynamixel only" "$o" -- \
  "$sim" --scenario static --port /dev/null --out "$o" --no-plots
expect sim-out-required 106 "--out" "$o" -- "$sim" --scenario static
[ -e "$tmp/v.avi" ] && { echo "FAIL video-without-vision: left $tmp/v.avi" >&2; failures=$((failures + 1)); }

# --- follow_compare: every name, path and seed checked before any run ---
cmp="$bin/follow_compare"
expect compare-unknown-controller 1 "--controllers: unknown 'pid' \(known: servo, mpc" "$o" -- \
  "$cmp" --controllers pid --scenarios static --out "$o" --no-plots --no-progress
expect compare-repeated-controller 1 "--controllers: 'servo' is given twice" "$o" -- \
  "$cmp" --controllers servo,servo --scenarios static --out "$o" --no-plots --no-progress
expect compare-empty-seed 1 "--seeds: '1,,2' has an empty item" "$o" -- \
  "$cmp" --seeds 1,,2 --scenarios static --out "$o" --no-plots --no-progress
expect compare-bad-seed 1 "--seeds: seed 'x' is not a whole number" "$o" -- \
  "$cmp" --seeds 1,x --scenarios static --out "$o" --no-plots --no-progress
expect compare-unknown-scenario 1 "scenario 'no-such'" "$o" -- \
  "$cmp" --scenarios static,no-such --out "$o" --no-plots --no-progress
expect compare-bad-set 1 "\(--set\): unknown key 'camera.fq_px'" "$o" -- \
  "$cmp" --scenarios static --set camera.fq_px=3 --out "$o" --no-plots --no-progress
expect compare-jobs-range 105 "^--jobs: '0' is outside 1 .. 1024$" "$o" -- \
  "$cmp" --jobs 0 --out "$o"

# --- follow_tune ---
tune="$bin/follow_tune"
expect tune-unknown-parameter 1 "\(--set\): unknown key 'controller.servo.K9'" "$o" -- \
  "$tune" --spec "$tmp/spec-unknown.yaml" --out "$o" --no-plots --no-progress
expect tune-unknown-controller 1 "controller: unknown 'pid'" "$o" -- \
  "$tune" --spec "$tmp/spec-pid.yaml" --out "$o" --no-plots --no-progress
expect tune-grid-too-big 1 "make 1e\+10 settings" "$o" -- \
  "$tune" --spec "$tmp/spec-huge.yaml" --out "$o" --no-plots --no-progress
expect tune-bad-shard 1 "3/2" "$o" -- \
  "$tune" --spec "$tmp/spec.yaml" --shard 3/2 --out "$o" --no-plots --no-progress

# --- follow_soak ---
soak="$bin/follow_soak"
expect soak-duration-zero 105 "^--duration: must be positive, got 0" "$o" -- "$soak" --duration 0 --out "$o"
expect soak-duration-negative 105 "^--duration: must be positive, got -2" "$o" -- "$soak" --duration -2 --out "$o"
expect soak-duration-nan 105 "^--duration: 'nan' is not a finite number" "$o" -- "$soak" --duration nan --out "$o"
expect soak-duration-too-long 1 "key 'duration_s': a run of 1e\+12 s" "$o" -- \
  "$soak" --runs 1 --duration 1e12 --out "$o" --no-progress
expect soak-unknown-controller 1 "--controllers: unknown 'pid'" "$o" -- \
  "$soak" --runs 1 --controllers pid --out "$o" --no-progress
expect soak-seed-wraps 1 "goes past the largest seed" "$o" -- \
  "$soak" --runs 2 --seed 9223372036854775807 --out "$o" --no-progress

# --- follow_faults ---
expect faults-unknown-controller 1 "--controllers: unknown 'pid'" "$o" -- \
  "$bin/follow_faults" --controllers pid --out "$o"
expect faults-rate-range 105 "^--drop-rate: '2' is outside 0 .. 1$" "$o" -- \
  "$bin/follow_faults" --drop-rate 2 --out "$o"

# --- follow_robot: refused before the bus or the camera is touched ---
robot="$bin/follow_robot"
expect robot-duration-negative 105 "^--duration: must be 0 or more, got -1" "$o" -- \
  "$robot" --input none.avi --dry-run --duration -1 --out "$o"
expect robot-dry-run-with-port 108 "^--port excludes --dry-run$" "$o" -- \
  "$robot" --input none.avi --dry-run --port /dev/ttyUSB0 --out "$o"
expect robot-video-unwritable 1 "--video /proc/x/v.avi: cannot write" "$o" -- \
  "$robot" --input none.avi --dry-run --video /proc/x/v.avi --out "$o"
expect robot-unknown-controller 105 "^--controller: .*pid" "$o" -- \
  "$robot" --input none.avi --dry-run --controller pid --out "$o"
expect robot-solver-with-servo 1 "--solver picks the backend of --controller mpc" "$o" -- \
  "$robot" --input none.avi --dry-run --solver ceres --out "$o"
expect robot-variant-unknown-key 1 "bad-key.yaml:3 \\(set\\): unknown key 'controller.servo.K9'" "$o" -- \
  "$robot" --input none.avi --dry-run --variant "$tmp/bad-key.yaml" --out "$o"

# --- the bus emulator and the perception tools ---
expect emulator-duration-negative 105 "^--duration: must be 0 or more, got -1" - -- \
  "$bin/dxl_bus_emulator" --duration -1
expect emulator-record-unwritable 1 "--record /proc/x/r.csv: cannot write" - -- \
  "$bin/dxl_bus_emulator" --duration 0.1 --record /proc/x/r.csv
expect track-max-frames-zero 105 "^--max-frames: '0' is outside 1 .. " "$o" -- \
  "$bin/follow_track" --input none.avi --max-frames 0 --out "$o"
expect track-size-lr-negative 105 "^--size-lr: '-1' is outside 0 .. 1$" "$o" -- \
  "$bin/follow_track" --input none.avi --size-lr -1 --out "$o"
printf 'frame,x,y,w,h,score,state\n1,1,1,5,5,1,tracking\n' > "$tmp/boxes.csv"
printf '1,1,5,5\n' > "$tmp/gt.txt"
expect eval-curve-unwritable 1 "--curve /proc/x/c.csv: cannot write" - -- \
  "$bin/follow_eval" --pred "$tmp/boxes.csv" --gt "$tmp/gt.txt" --curve /proc/x/c.csv
# --curve may name a new folder; a failed evaluation takes it back.
expect eval-bad-gt 1 "cannot open box file .*no-gt.txt" "$tmp/ev" -- \
  "$bin/follow_eval" --pred "$tmp/boxes.csv" --gt "$tmp/no-gt.txt" --curve "$tmp/ev/c.csv"
"$bin/follow_eval" --pred "$tmp/boxes.csv" --gt "$tmp/gt.txt" --curve "$tmp/ev/c.csv" > /dev/null 2>&1 \
  && [ -s "$tmp/ev/c.csv" ] || { echo "FAIL eval-curve-new-folder: no curve in a new folder" >&2; failures=$((failures + 1)); }

# A 640x480 video for a robot whose camera is 16:9 is refused (it would be stretched).
"$sim" --scenario line --sensor vision --duration 0.2 --video "$tmp/cam.avi" --out "$tmp/render" \
  --no-plots > /dev/null 2>&1 || { echo "FAIL: could not render a test video" >&2; failures=$((failures + 1)); }
expect robot-input-aspect 1 "--input: 640x480 input, 1920x1080 .*another aspect ratio" "$o" -- \
  "$robot" --input "$tmp/cam.avi" --dry-run --set camera.width_px=1920 --set camera.height_px=1080 \
  --set camera.fx_px=600 --set camera.fy_px=600 --set camera.cx_px=960 --set camera.cy_px=540 \
  --out "$o"
# The robot file gives fy: an fx overridden alone would leave it, a non-square camera.
expect robot-fx-alone 1 "key 'camera.fx_px': overridden, but the file gives fy_px" "$o" -- \
  "$robot" --input "$tmp/cam.avi" --dry-run --set camera.fx_px=600 --out "$o"

# --- A run that fails after it wrote some of its outputs leaves none of them ---
# Each program is made to fail at its last step: one of its result files is a folder, so that
# file cannot be written after the others were. Staged outputs are renamed only when every one
# of them is complete; written in place, the files before it would be left looking like a result.
# expect_no_result NAME PATTERN OUT_DIR FILES... -- COMMAND...: COMMAND fails, stderr matches
# PATTERN somewhere, and none of FILES (relative to OUT_DIR) nor a temporary .*.tmp exists.
expect_no_result() {
  local name="$1" pattern="$2" dir="$3"
  shift 3
  local files=()
  while [ "$1" != "--" ]; do files+=("$1"); shift; done
  shift
  local rc=0
  "$@" > "$tmp/stdout" 2> "$tmp/stderr" < /dev/null || rc=$?
  if [ "$rc" -eq 0 ]; then
    echo "FAIL $name: exit 0 although a result could not be written" >&2
    failures=$((failures + 1))
  elif ! grep -Eq -- "$pattern" "$tmp/stderr"; then
    echo "FAIL $name: stderr does not match /$pattern/: $(head -n 3 "$tmp/stderr")" >&2
    failures=$((failures + 1))
  fi
  for f in "${files[@]}"; do
    if [ -e "$dir/$f" ]; then
      echo "FAIL $name: left $dir/$f behind" >&2
      failures=$((failures + 1))
    fi
  done
  if compgen -G "$dir/.*.tmp" > /dev/null; then
    echo "FAIL $name: left a temporary file: $(ls -a "$dir")" >&2
    failures=$((failures + 1))
  fi
}
blocked() { mkdir -p "$1/$2"; }  # a folder where the program's result file goes
blocked "$tmp/b-sim" summary.json
expect_no_result sim-staged "summary.json: is a folder" "$tmp/b-sim" trace.csv -- \
  "$sim" --scenario static --duration 1 --out "$tmp/b-sim" --no-plots
blocked "$tmp/b-cmp" report.md
expect_no_result compare-staged "report.md: is a folder" "$tmp/b-cmp" results.csv -- \
  "$cmp" --scenarios static --duration 1 --out "$tmp/b-cmp" --no-plots --no-progress
blocked "$tmp/b-soak" soak.md
expect_no_result soak-staged "soak.md: is a folder" "$tmp/b-soak" soak.csv -- \
  "$soak" --runs 1 --duration 1 --out "$tmp/b-soak" --no-progress
blocked "$tmp/b-faults" faults.md
expect_no_result faults-staged "faults.md: is a folder" "$tmp/b-faults" faults.csv -- \
  "$bin/follow_faults" --scenario static --cases none --duration 1 --out "$tmp/b-faults"
blocked "$tmp/b-robot" summary.json
expect_no_result robot-staged "summary.json: is a folder" "$tmp/b-robot" trace.csv control.csv \
  frames.csv -- "$robot" --input "$tmp/cam.avi" --dry-run --duration 0.5 --video "$tmp/b-overlay.avi" \
  --out "$tmp/b-robot"
[ -e "$tmp/b-overlay.avi" ] && { echo "FAIL robot-staged: left the video of a failed run" >&2; failures=$((failures + 1)); }
compgen -G "$tmp/.b-overlay*" > /dev/null && { echo "FAIL robot-staged: left a temporary video" >&2; failures=$((failures + 1)); }
blocked "$tmp/b-track" summary.json
expect_no_result track-staged "summary.json: is a folder" "$tmp/b-track" boxes.csv -- \
  "$bin/follow_track" --input "$tmp/cam.avi" --init 300,150,40,120 --max-frames 2 --out "$tmp/b-track"

# --- A rerun clears the outputs of the earlier run that the new one does not make ---
# follow_compare: the earlier matrix's overlay of a scenario no longer compared, and its run
# folders, go; a file follow_compare did not write stays.
"$cmp" --scenarios static,line --duration 1 --out "$tmp/re-cmp" --no-plots --no-progress > /dev/null 2>&1 \
  || { echo "FAIL: first comparison failed" >&2; failures=$((failures + 1)); }
touch "$tmp/re-cmp/line.png" "$tmp/re-cmp/notes.png"  # as if plot_compare.py had drawn line
"$cmp" --scenarios static --duration 1 --out "$tmp/re-cmp" --no-plots --no-progress > /dev/null 2>&1 \
  || { echo "FAIL: second comparison failed" >&2; failures=$((failures + 1)); }
for stale in line.png runs/line; do
  [ -e "$tmp/re-cmp/$stale" ] && { echo "FAIL compare-rerun: stale $stale left beside the new results" >&2; failures=$((failures + 1)); }
done
grep -q "^line," "$tmp/re-cmp/results.csv" && { echo "FAIL compare-rerun: results.csv still lists line" >&2; failures=$((failures + 1)); }
[ -e "$tmp/re-cmp/notes.png" ] || { echo "FAIL compare-rerun: removed notes.png, a file it did not write" >&2; failures=$((failures + 1)); }
[ -s "$tmp/re-cmp/runs/static/servo/seed1/summary.json" ] || { echo "FAIL compare-rerun: no new run" >&2; failures=$((failures + 1)); }
# A results.csv that follow_compare did not write is refused, not overwritten.
mkdir -p "$tmp/foreign" && echo "mine" > "$tmp/foreign/results.csv"
expect compare-foreign-results 1 "results.csv was not written by follow_compare" - -- \
  "$cmp" --scenarios static --duration 1 --out "$tmp/foreign" --no-plots --no-progress
grep -qx mine "$tmp/foreign/results.csv" || { echo "FAIL compare-foreign-results: overwrote it" >&2; failures=$((failures + 1)); }
# follow_tune --no-plots: the Pareto plot of an earlier sweep goes.
mkdir -p "$tmp/re-tune" && touch "$tmp/re-tune/pareto.png"
printf 'controller: servo\nscenarios: [static]\nset: {duration_s: 3}\nparameters:\n  controller.servo.K1: {values: [1, 2]}\n' \
  > "$tmp/spec-short.yaml"
"$tune" --spec "$tmp/spec-short.yaml" --out "$tmp/re-tune" --no-plots --no-progress > /dev/null 2>&1 \
  || { echo "FAIL: short sweep failed" >&2; failures=$((failures + 1)); }
[ -e "$tmp/re-tune/pareto.png" ] && { echo "FAIL tune-rerun: stale pareto.png beside a new best.yaml" >&2; failures=$((failures + 1)); }
[ -s "$tmp/re-tune/best.yaml" ] || { echo "FAIL tune-rerun: no best.yaml" >&2; failures=$((failures + 1)); }

# --- every program answers --version ---
for p in follow_sim follow_compare follow_tune follow_soak follow_faults follow_robot follow_track \
         follow_eval follow_bench dxl_tool dxl_bus_emulator; do
  if ! "$bin/$p" --version 2> /dev/null | grep -Eq "^pantilt_follow [0-9]+\.[0-9]+\.[0-9]+ \(git "; then
    echo "FAIL $p --version" >&2
    failures=$((failures + 1))
  fi
done

[ "$failures" -eq 0 ] || { echo "$failures bad-invocation check(s) failed" >&2; exit 1; }
echo "bad invocations: all refused as expected"
