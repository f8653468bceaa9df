#!/usr/bin/env bash
# Builds the libFuzzer targets with Clang in build-fuzz/ and runs each for a bounded time on a
# copy of its seed corpus (tests/fuzz/corpus/<target>/ is never written to).
#
#   scripts/fuzz.sh [SECONDS_PER_TARGET [TARGET...]]    default: 60 s, every target
#
# Per target it prints executions, exec/s, coverage, features and crashes; artifacts (crash-*,
# timeout-*, oom-*) and the grown corpus land in build-fuzz/fuzz/<target>/. Exits non-zero when
# any target found a crash, timeout, leak or out-of-memory input. FUZZ_JOBS=N builds with N jobs
# (default 2).
set -euo pipefail
cd "$(dirname "$0")/.."

readonly seconds="${1:-60}"
shift || true
readonly all_targets=(dxl_parser_fuzz scenario_loader_fuzz controller_fuzz)
targets=("$@")
[[ ${#targets[@]} -gt 0 ]] || targets=("${all_targets[@]}")
readonly build_dir=build-fuzz
readonly per_input_timeout_s=10
readonly rss_limit_mb=2048

if ! [[ "$seconds" =~ ^[0-9]+$ ]] || [[ "$seconds" -lt 1 ]]; then
  echo "usage: $0 [SECONDS_PER_TARGET [TARGET...]]" >&2
  exit 2
fi

# The whole build is instrumented (ASan, UBSan, libFuzzer's coverage hooks), so the libraries
# the targets link are coverage-guided too, not only the target's own file.
if [[ ! -f "$build_dir/CMakeCache.txt" ]]; then
  CC=clang CXX=clang++ cmake -S . -B "$build_dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DPANTILT_SANITIZE=ON -DCMAKE_CXX_FLAGS="-fsanitize=fuzzer-no-link" \
    -DPANTILT_BUILD_BENCH=OFF
fi
cmake --build "$build_dir" -j"${FUZZ_JOBS:-2}" --target "${targets[@]}"

# "#N DONE cov: C ft: F corp: ... exec/s: E" is libFuzzer's last status line;
# -print_final_stats=1 adds "stat::number_of_executed_units: N" and friends.
stat() { sed -n "s/^stat::$1: *//p" "$2" | tail -1 || true; }
status_field() {
  { grep -E '^#[0-9]+' "$2" || true; } | tail -1 | sed -n "s/.* $1: \([0-9]*\).*/\1/p"
}

failed=0
summary=()
for target in "${targets[@]}"; do
  work="$build_dir/fuzz/$target"
  rm -rf "$work"
  mkdir -p "$work/corpus" "$work/artifacts"
  cp tests/fuzz/corpus/"$target"/* "$work/corpus/"
  log="$work/fuzz.log"
  echo "== $target: ${seconds} s on a copy of tests/fuzz/corpus/$target ($log)"
  rc=0
  ASAN_OPTIONS="detect_leaks=1:abort_on_error=0" UBSAN_OPTIONS="print_stacktrace=1" \
    "$build_dir/bin/$target" "$work/corpus" -max_total_time="$seconds" \
    -print_final_stats=1 -timeout="$per_input_timeout_s" -rss_limit_mb="$rss_limit_mb" \
    -artifact_prefix="$work/artifacts/" >"$log" 2>&1 || rc=$?
  execs="$(stat number_of_executed_units "$log")"
  rate="$(stat average_exec_per_sec "$log")"
  cov="$(status_field cov "$log")"
  ft="$(status_field ft "$log")"
  # Slow units (slow-unit-*) are reported but are no failure; -timeout turns a hang into one.
  crashes="$(find "$work/artifacts" -type f \( -name 'crash-*' -o -name 'leak-*' -o \
    -name 'timeout-*' -o -name 'oom-*' \) | wc -l)"
  line="$target: executions ${execs:-?}, exec/s ${rate:-?}, cov ${cov:-?}, ft ${ft:-?}"
  line+=", crashes $crashes, rc $rc"
  echo "$line"
  summary+=("$line")
  if [[ $rc -ne 0 || $crashes -ne 0 ]]; then
    failed=1
    grep -E 'ERROR|SUMMARY|Test unit written' "$log" | head -5 || true
  fi
done

echo "== summary (${seconds} s per target)"
printf '%s\n' "${summary[@]}"
exit "$failed"
