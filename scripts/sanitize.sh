#!/usr/bin/env bash
# Builds everything except the benchmarks with AddressSanitizer, LeakSanitizer and
# UndefinedBehaviorSanitizer into build-sanitize/ and runs the whole test suite there.
# Any sanitizer report fails the test that triggered it (halt_on_error, no UB recovery).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
# -O1 -g1: optimised enough for the closed-loop tests to stay quick, with line tables for the
# reports; full debug info would double the build time without better reports.
cmake -S . -B build-sanitize -DPANTILT_SANITIZE=ON -DPANTILT_BUILD_BENCH=OFF \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1"
cmake --build build-sanitize -j"$(nproc)"
export ASAN_OPTIONS="halt_on_error=1:detect_leaks=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
ctest --test-dir build-sanitize --output-on-failure -j"$(nproc)"
