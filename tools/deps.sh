#!/usr/bin/env bash
# Installs the Debian packages that transformable needs and that are missing.
# Only what is missing is installed, so a second run costs one dpkg query.
# Usage: tools/deps.sh
set -euo pipefail
pkgs=(cmake make g++ pkg-config
      libopenvdb-dev libboost-iostreams-dev libtbb-dev libembree-dev libglm-dev
      libopenexr-dev libassimp-dev nlohmann-json3-dev libcli11-dev libtinygltf-dev
      libgtest-dev libbenchmark-dev libpng-dev assimp-testmodels
      libfcl-dev libompl-dev libboost-serialization-dev libboost-filesystem-dev libboost-system-dev
                                 # the peers of the collision and planning benchmarks (OMPL links Boost)
      libboost-graph-dev         # Boykov-Kolmogorov max-flow: the second level's expansion steps
      clang libclang-rt-14-dev   # the sanitizer build and the libFuzzer targets
      slurm-wlm munge jq         # ctest -L cluster: tools/slurm on a throwaway local Slurm cluster
      chromium)                  # the headless viewer test
# Node.js and npm build the web viewer and run the glTF validator; the machine may carry its own.
if ! command -v npm >/dev/null 2>&1; then pkgs+=(nodejs npm); fi
missing=()
for p in "${pkgs[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
echo "transformable: installing missing Debian packages: ${missing[*]}" >&2
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >&2
