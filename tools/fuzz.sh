#!/usr/bin/env bash
# Builds the libFuzzer targets with clang into build-fuzz/ (fuzz/CMakeLists.txt) and runs each
# for a bounded number of inputs from the seed corpus in tests/fuzz/<target>/ (plus Debian's
# BVH test files for the BVH reader). Every file in tests/fuzz/regressions/<target>/ (the
# inputs that once crashed a target) is run first. New inputs go to build-fuzz/corpus/, crashes
# to build-fuzz/crash-<target>-*; copy a crash into tests/fuzz/regressions/<target>/ when
# fixing it.
# Usage: tools/fuzz.sh              (FUZZ_RUNS=N inputs per target, default 100000)
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -f build-fuzz/CMakeCache.txt ]; then
  CXX=clang++ cmake -S fuzz -B build-fuzz -DCMAKE_BUILD_TYPE=Debug >&2
fi
cmake --build build-fuzz -j "${JOBS:-2}" >&2
runs=${FUZZ_RUNS:-100000}
export ASAN_OPTIONS="abort_on_error=1:detect_leaks=1"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
for target in scene_json skeleton_json bvh; do
  bin=build-fuzz/fuzz_$target
  log=build-fuzz/$target.log
  if compgen -G "tests/fuzz/regressions/$target/*" > /dev/null; then
    if ! "$bin" tests/fuzz/regressions/$target/* > "$log" 2>&1; then
      tail -n 40 "$log" >&2
      echo "fuzz: $target: a regression input crashes again" >&2
      exit 1
    fi
  fi
  work=build-fuzz/corpus/$target
  mkdir -p "$work"
  seeds=("tests/fuzz/$target")
  if [ "$target" = bvh ] && [ -d /usr/share/assimp/models/BVH ]; then seeds+=(/usr/share/assimp/models/BVH); fi
  echo "fuzz: $target: $runs inputs" >&2
  if ! "$bin" -runs="$runs" -seed=1 -max_len=8192 -timeout=10 -rss_limit_mb=2048 \
         -dict="fuzz/$target.dict" -artifact_prefix="build-fuzz/crash-$target-" "$work" "${seeds[@]}" > "$log" 2>&1; then
    tail -n 40 "$log" >&2
    echo "fuzz: $target found a crash (see build-fuzz/crash-$target-*)" >&2
    exit 1
  fi
  grep -E "^#[0-9]+.*DONE|Done [0-9]+ runs" "$log" | tail -n 1 >&2 || true
done
echo "fuzz: no crashes" >&2
