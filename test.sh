#!/usr/bin/env bash
# Installs missing Debian packages, builds Release into build/ and runs every test: the unit,
# bad-input and web tests (ctest in build/), then the same unit and bad-input tests under
# AddressSanitizer + UndefinedBehaviorSanitizer (tools/sanitize.sh, build-asan/), then the
# libFuzzer targets for a bounded number of inputs (tools/fuzz.sh, build-fuzz/).
# TRANSFORMABLE_QUICK=1 stops after the first ctest run.
set -euo pipefail
cd "$(dirname "$0")"
tools/deps.sh
tools/build.sh
(cd build && ctest --output-on-failure -j "${JOBS:-2}")
if [ "${TRANSFORMABLE_QUICK:-0}" = 1 ]; then exit 0; fi
tools/sanitize.sh
tools/fuzz.sh
