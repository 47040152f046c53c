#!/usr/bin/env bash
# Quick start: installs missing Debian packages, builds Release into build/,
# and runs the default scene (or the scene given) into out/<scene name>/.
set -euo pipefail
cd "$(dirname "$0")"
scene=${1:-scenes/car-robot/scene.json}
if [ -d "$scene" ]; then scene="$scene/scene.json"; fi
tools/deps.sh build
tools/build.sh
name=$(basename "$(dirname "$scene")")
echo "transformable: running $scene" >&2
./build/transformable prepare "$scene"
