#!/usr/bin/env bash
# The Dynamixel programs end to end: the bus emulator on a pty, dxl_tool against it (including
# every refusal that protects a robot or a file), and follow_sim through the drivers on that
# external bus; the emulator's goal record is checked.
set -euo pipefail
bin_dir="$1"
out="$(mktemp -d)"
link="$out/dxl"
# A generous reply margin: on a loaded CI host the emulator's thread may wait its turn.
tool() { "$bin_dir/dxl_tool" --port "$link" --timeout-margin 0.5 "$@"; }
fail() { echo "FAIL: $*" >&2; cat "$out/emulator.log" >&2 2>/dev/null || true; exit 1; }
emulator=""
cleanup() { [ -n "$emulator" ] && kill "$emulator" 2>/dev/null || true; rm -rf "$out"; }
trap cleanup EXIT
wait_for() { for _ in $(seq 100); do [ -e "$1" ] && return 0; sleep 0.05; done; return 1; }

# --link never replaces or deletes a path it did not make.
echo precious > "$out/file"
if "$bin_dir/dxl_bus_emulator" --link "$out/file" --duration 1 > /dev/null 2> "$out/refused.txt"; then
  fail "the emulator accepted an existing file as --link"
fi
[ "$(cat "$out/file")" = precious ] || fail "the emulator changed the file given as --link"
grep -q "refusing" "$out/refused.txt" || fail "no clear refusal: $(cat "$out/refused.txt")"
if "$bin_dir/dxl_bus_emulator" --ids 300 --duration 1 > /dev/null 2>&1; then fail "--ids 300 accepted"; fi

# The servos answer at 1 Mbps only, as a configured robot's do.
"$bin_dir/dxl_bus_emulator" --ids 1,2 --wheel-ids 3,4 --baud 1000000 --link "$link" --duration 60 \
  --record "$out/goals.csv" > "$out/emulator.log" 2>&1 &
emulator=$!
wait_for "$link" || fail "the emulator did not create $link"

# Scanning tries the common bauds, 57600 first, with progress, and finds them at 1 M.
tool scan > "$out/scan.txt" 2> "$out/scan.err" || fail "scan failed"
head -1 "$out/scan.err" | grep -q "57600" || fail "scan did not start at 57600: $(cat "$out/scan.err")"
for id in 1 2 3 4; do grep -q "1000000 bd  id   $id" "$out/scan.txt" || fail "scan missed id $id: $(cat "$out/scan.txt")"; done
grep -q "^4 servo(s) found" "$out/scan.txt" || fail "scan found servos at a wrong baud: $(cat "$out/scan.txt")"
tool ping 2 > /dev/null || fail "ping 2 failed"

# Ids outside 0-252 never wrap onto another servo.
if tool write 257 led 1 > /dev/null 2>&1; then fail "write 257 accepted"; fi
if tool ping 300 > /dev/null 2>&1; then fail "ping 300 accepted"; fi
[ "$(tool read 1 led)" = "id 1 led (addr 65, 1 byte) = 0 (off)" ] || fail "id 257 reached servo 1"

# Values with units, by name or by address; writes confirmed; refusals explained.
grep -q "deg)" <<< "$(tool read 1 present_position)" || fail "read without units"
grep -q "present_position" <<< "$(tool read 1 132)" || fail "read by address"
grep -q "(none)" <<< "$(tool read 1 hardware_error_status)" || fail "hardware error status not decoded"
grep -q "written and read back" <<< "$(tool write 1 led 1)" || fail "write not confirmed"
tool write 1 torque_enable 1 > /dev/null || fail "torque on"
if tool write 1 velocity_limit 100 > /dev/null 2> "$out/eeprom.txt"; then fail "EEPROM write with torque on"; fi
grep -q "torque off" "$out/eeprom.txt" || fail "EEPROM refusal not explained: $(cat "$out/eeprom.txt")"
tool write 1 torque_enable 0 > /dev/null || fail "torque off"

# move: refuses a target outside the limits (naming them, printing no state it never read),
# exits 1 when it does not arrive, and holds the head where it is by default.
if tool move 200 0 > "$out/far.txt" 2> "$out/far.err"; then fail "move beyond the limits accepted"; fi
grep -q "outside the limits pan \[-148.97 deg, 148.97 deg\]" "$out/far.err" || fail "limits not named: $(cat "$out/far.err")"
[ ! -s "$out/far.txt" ] || fail "move printed a state it never read: $(cat "$out/far.txt")"
if tool move 30 0 --timeout 0.1 > /dev/null 2> "$out/late.err"; then fail "move exited 0 without arriving"; fi
grep -q "did not arrive" "$out/late.err" || fail "no 'did not arrive': $(cat "$out/late.err")"
tool move 20 5 > "$out/move.txt" || fail "move failed"
grep -q "holding" "$out/move.txt" || fail "move does not say that it holds"
[ "$(tool read 1 torque_enable)" = "id 1 torque_enable (addr 64, 1 byte) = 1 (on)" ] || fail "move let the joint drop"
grep -q "rad)" <<< "$(tool --rad read 2 present_position)" || fail "--rad not honoured"
# The move armed the Bus Watchdog (100 ms); with the tool gone it trips: a goal is refused, and
# why. Not polled: every instruction packet to servo 2 restarts its watchdog, so on a fast host
# a poll loop kept it from ever tripping. Three periods of silence, then check.
sleep 0.3
grep -q "tripped" <<< "$(tool read 2 bus_watchdog)" || fail "servo 2's Bus Watchdog did not trip"
if tool write 2 goal_position 2100 > /dev/null 2> "$out/tripped.err"; then fail "goal accepted by a tripped servo"; fi
grep -q "Bus Watchdog has tripped" "$out/tripped.err" || fail "watchdog refusal not explained: $(cat "$out/tripped.err")"

# spin: refuses a joint servo unless forced; forced, it stops short of the limit and restores.
if tool spin 1 30 --duration 0.2 > /dev/null 2> "$out/spin.err"; then fail "spin of the pan accepted"; fi
grep -q "not a wheel" "$out/spin.err" || fail "spin refusal not explained: $(cat "$out/spin.err")"
grep -q "= 3 (position)" <<< "$(tool read 1 operating_mode)" || fail "a refused spin changed the mode"
tool write 1 torque_enable 0 > /dev/null && tool write 1 max_position_limit 2400 > /dev/null || fail "limit setup"
tool spin 1 90 --duration 3 --force > "$out/forced.txt" || fail "forced spin failed"
grep -q "stopped short of the position limit" "$out/forced.txt" || fail "forced spin ran to the end: $(cat "$out/forced.txt")"
position=$(tool read 1 present_position | sed 's/.*= \(-\?[0-9]*\) .*/\1/')
[ "$position" -le 2400 ] || fail "forced spin passed the 2400-tick limit: $position"
grep -q "= 3 (position)" <<< "$(tool read 1 operating_mode)" || fail "forced spin did not restore the mode"
tool spin 3 45 --duration 0.3 > "$out/wheel.txt" 2>&1 || fail "wheel spin failed: $(cat "$out/wheel.txt")"
grep -q "rounds to" "$out/wheel.txt" || fail "spin does not say how it rounds: $(cat "$out/wheel.txt")"

# reboot and clear.
grep -q "rebooted" <<< "$(tool reboot 2)" || fail "reboot"
grep -q "cleared" <<< "$(tool clear 2)" || fail "clear"

"$bin_dir/follow_sim" --scenario static --duration 2 --drivers dynamixel --port "$link" \
  --out "$out/run" --no-plots > /dev/null 2> "$out/sim.err" || fail "follow_sim on the external bus failed: $(cat "$out/sim.err")"
grep -q "bring-up: servo 4 (right wheel): XL430-W250" "$out/sim.err" || fail "no bring-up report: $(cat "$out/sim.err")"
grep -q '"limit_violations": 0' "$out/run/summary.json" || fail "the run broke a limit"
kill -INT "$emulator"
wait "$emulator" || true
emulator=""
[ -s "$out/goals.csv" ] || fail "the emulator recorded no goals"

# A silent bus: factory-fresh servos at 57600; the bring-up says which baud answers.
"$bin_dir/dxl_bus_emulator" --ids 1,2 --wheel-ids 3,4 --baud 57600 --link "$link" --duration 30 \
  > "$out/emulator.log" 2>&1 &
emulator=$!
wait_for "$link" || fail "the second emulator did not create $link"
if "$bin_dir/follow_sim" --scenario static --duration 1 --drivers dynamixel --port "$link" \
  --out "$out/silent" --no-plots > /dev/null 2> "$out/silent.err"; then fail "follow_sim ran on a silent bus"; fi
grep -q "at 57600 bd ids 1, 2, 3, 4 answer (the factory default)" "$out/silent.err" \
  || fail "the baud probe did not name 57600: $(cat "$out/silent.err")"
kill -INT "$emulator"
wait "$emulator" || true
emulator=""

# An emulator without --baud answers at every rate: the scan counts its 4 servos once, says so,
# and in a log file draws no carriage returns (one line per rate).
"$bin_dir/dxl_bus_emulator" --ids 1,2 --wheel-ids 3,4 --link "$link" --duration 30 \
  > "$out/emulator.log" 2>&1 &
emulator=$!
wait_for "$link" || fail "the third emulator did not create $link"
tool scan --each --first 1 --last 4 > "$out/any.txt" 2> "$out/any.err" || fail "scan of any-rate bus failed"
grep -q "^4 servo(s) found" "$out/any.txt" || fail "the same servos counted at every rate: $(cat "$out/any.txt")"
grep -q "^note: servos answered at 6 baud rates" "$out/any.txt" || fail "no note of the rates: $(cat "$out/any.txt")"
grep -q $'\r' "$out/any.err" && fail "scan --each drew carriage returns into a log file"
[ "$(wc -l < "$out/any.err")" -eq 6 ] || fail "expected one progress line per rate: $(cat "$out/any.err")"
echo "dxl tools end-to-end: all checks passed"
