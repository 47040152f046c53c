#!/usr/bin/env bash
# Configures (once) and builds Release into build/ incrementally, with -j2.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -f build/CMakeCache.txt ]; then
  cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >&2
fi
cmake --build build -j "${JOBS:-2}" >&2
