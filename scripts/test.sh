#!/usr/bin/env bash
# Installs what is missing, builds, and runs the whole test suite, each test once:
#   - the Release build (build/, every program): the programs' end-to-end shell tests;
#   - the sanitizer build (build-sanitize/, scripts/sanitize.sh): every GoogleTest suite under
#     AddressSanitizer + LeakSanitizer + UndefinedBehaviorSanitizer, with assertions on.
# Running the suites in both builds would take the CI run on this project's 2-core machine
# close to its 20-minute limit. PANTILT_SANITIZE_PASS=0 runs everything on the Release build
# instead (quicker, no sanitizers).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
if [ "${PANTILT_SANITIZE_PASS:-1}" = 0 ]; then
  ctest --test-dir build --output-on-failure -j"$(nproc)"
  exit 0
fi
# The programs' end-to-end tests (label `program`, tests/apps); sanitize.sh runs all the others.
ctest --test-dir build --output-on-failure -j"$(nproc)" -L program
bash scripts/sanitize.sh
