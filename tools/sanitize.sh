#!/usr/bin/env bash
# The sanitizer build: everything with AddressSanitizer and UndefinedBehaviorSanitizer in its
# own tree (build-asan/, -O1), then the unit tests and the bad-input suite under it.
# Usage: tools/sanitize.sh            (./test.sh runs it)
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -f build-asan/CMakeCache.txt ]; then
  cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g1" \
        -DTRANSFORMABLE_SANITIZE=ON -DTRANSFORMABLE_BUILD_BENCHMARKS=OFF -DTRANSFORMABLE_WEB=OFF >&2
fi
cmake --build build-asan -j "${JOBS:-2}" >&2
# Leaks are reported too; TBB's and OpenVDB's process-lifetime singletons are not leaks. A runaway
# allocation (invalid/OutOfMemory.off) throws std::bad_alloc, as it does under the release
# build's memory limit: the sanitizer build imports meshes in-process (src/io/MeshIO.cpp).
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=0:allocator_may_return_null=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
export LSAN_OPTIONS="suppressions=$PWD/tools/lsan.supp:print_suppressions=0"
cd build-asan
ctest --output-on-failure -j "${JOBS:-2}" -L "unit|badinput"
