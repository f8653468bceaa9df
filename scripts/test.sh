#!/usr/bin/env bash
# Installs what is missing, builds, and runs the whole test suite (CTest + GoogleTest) on the
# Release build. PANTILT_SANITIZE_PASS=1 adds a second pass: the libraries and the GoogleTest
# suites under AddressSanitizer + UndefinedBehaviorSanitizer (scripts/sanitize.sh). It is off by
# default because on this project's 2-core CI machine the two passes together take close to
# the CI run's 20-minute limit.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
ctest --test-dir build --output-on-failure -j"$(nproc)"
if [ "${PANTILT_SANITIZE_PASS:-0}" = 1 ]; then
  bash scripts/sanitize.sh
fi
