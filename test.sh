#!/usr/bin/env bash
# Installs missing Debian packages, builds Release into build/ and runs every test.
set -euo pipefail
cd "$(dirname "$0")"
tools/deps.sh
tools/build.sh
cd build
ctest --output-on-failure -j "${JOBS:-2}"
