#!/usr/bin/env bash
# Builds the libraries and every GoogleTest suite with AddressSanitizer, LeakSanitizer and
# UndefinedBehaviorSanitizer into build-sanitize/ and runs those suites there. Any sanitizer
# report fails the test that triggered it (halt_on_error, no UB recovery).
#   scripts/sanitize.sh          GoogleTest suites (what scripts/test.sh and CI run)
#   scripts/sanitize.sh --all    also the programs and their end-to-end shell tests
# The default keeps the CI run well inside its time limit on a 2-core machine; the programs'
# shell tests drive the same library code the suites cover, and scripts/test.sh runs them on
# the Release build.
set -euo pipefail
cd "$(dirname "$0")/.."
all=0
[ "${1:-}" = "--all" ] && all=1
bash scripts/setup.sh
# -O1 -g1: optimised enough for the closed-loop tests to stay quick, with line tables for the
# reports; full debug info would double the build time without better reports.
cmake -S . -B build-sanitize -DPANTILT_SANITIZE=ON -DPANTILT_BUILD_BENCH=OFF \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1"
export ASAN_OPTIONS="halt_on_error=1:detect_leaks=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
if [ "$all" = 1 ]; then
  cmake --build build-sanitize -j"$(nproc)"
  ctest --test-dir build-sanitize --output-on-failure -j"$(nproc)"
else
  suites=$(sed -n 's/^pantilt_add_test_executable(\([a-z_]*\).*/\1/p' tests/*/CMakeLists.txt)
  # shellcheck disable=SC2086
  cmake --build build-sanitize -j"$(nproc)" --target $suites
  # Only the suites' tests: the shell tests' programs are not built in this mode.
  ctest --test-dir build-sanitize --output-on-failure -j"$(nproc)" \
    -LE program
fi
