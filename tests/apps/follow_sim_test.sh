#!/usr/bin/env bash
# End-to-end check of follow_sim: outputs, byte-identical reruns, plots, and bad-input errors.
set -euo pipefail
bin="$1"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

run() { "$bin" --scenario paper-circle --duration 5 --sensor noisy "$@"; }

run --seed 3 --out "$out/a" --no-plots >/dev/null
run --seed 3 --out "$out/b" --no-plots >/dev/null
cmp -s "$out/a/trace.csv" "$out/b/trace.csv" || fail "trace.csv differs between identical runs"
cmp -s "$out/a/summary.json" "$out/b/summary.json" || fail "summary.json differs between identical runs"
run --seed 4 --out "$out/c" --no-plots >/dev/null
cmp -s "$out/a/trace.csv" "$out/c/trace.csv" && fail "a different seed gave the same noisy trace"

header="$(head -1 "$out/a/trace.csv")"
for col in t u_px v_px v2_px h_px e_u_px e_v_px e_v2_px true_u_px true_v_px true_v2_px visible in_image \
           V_r_mps omega_r_radps omega_alpha_radps omega_beta_radps alpha_rad beta_rad \
           robot_x_m robot_y_m robot_theta_rad human_x_m human_y_m solve_ms; do
  echo ",$header," | grep -q ",$col," || fail "trace.csv lacks column $col"
done
rows=$(($(wc -l < "$out/a/trace.csv") - 1))
[ "$rows" -eq 200 ] || fail "expected 200 rows (5 s at 40 Hz), got $rows"
for key in '"scenario"' '"controller"' '"seed": 3' '"controller_params"' '"K1"' '"lambda1"' \
           '"camera"' '"mount_height_m"' '"human_height_m"' '"H_px"' '"rms_e_u_px"' \
           '"rms_e_h_px"' '"visible_fraction"' '"limit_violations"' '"solve_ms_p99"' '"settle_s"'; do
  grep -q "$key" "$out/a/summary.json" || fail "summary.json lacks $key"
done

# With --timing the solve times are measured, so they are numbers rather than null.
run --seed 3 --out "$out/t" --no-plots --timing >/dev/null
grep -q '"solve_ms_p50": null' "$out/t/summary.json" && fail "--timing left solve_ms_p50 null"

run --seed 3 --out "$out/p" >/dev/null
for png in figure5 fig5_pan_tilt_rates fig5_base_speed fig5_errors fig5_half_height fig5_pan_tilt_angles \
           paths; do
  [ -s "$out/p/$png.png" ] || fail "missing plot $png.png"
done
# A rerun without plots removes the plots of the earlier trace (follow_sim owns them).
run --seed 4 --out "$out/p" --no-plots >/dev/null
ls "$out/p"/*.png >/dev/null 2>&1 && fail "stale plots left beside a new trace: $(ls "$out/p")"
[ -s "$out/p/trace.csv" ] || fail "the rerun wrote no trace"

if "$bin" --scenario paper-circle --set camera.fq_px=3 --out "$out/e" 2>"$out/err.txt"; then
  fail "an unknown --set key was accepted"
fi
grep -q "camera.fq_px" "$out/err.txt" || fail "the error does not name the bad key"
"$bin" --list | grep -qx paper-circle || fail "--list does not show paper-circle"
# Hardware in the loop through the Dynamixel drivers over an in-process emulated bus.
"$bin" --scenario static --duration 3 --drivers dynamixel --out "$out/hil" --no-plots > /dev/null \
  || fail "--drivers dynamixel failed"
grep -q "\"limit_violations\": 0" "$out/hil/summary.json" || fail "HIL run broke a limit"
echo "follow_sim end-to-end: all checks passed"
