#!/usr/bin/env bash
# Installs what is missing, builds, and runs the whole test suite (CTest + GoogleTest) twice:
# on the Release build, then on an AddressSanitizer + UndefinedBehaviorSanitizer build.
# PANTILT_SKIP_SANITIZE=1 skips the second pass (for a quick local check).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
ctest --test-dir build --output-on-failure -j"$(nproc)"
if [ "${PANTILT_SKIP_SANITIZE:-0}" != 1 ]; then
  bash scripts/sanitize.sh
fi
