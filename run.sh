#!/usr/bin/env bash
# Quick start: installs missing Debian packages, builds Release into build/,
# and runs the default scene (or the scene given) through the stages built so far.
set -euo pipefail
cd "$(dirname "$0")"
scene=${1:-scenes/car-robot/scene.json}
if [ -d "$scene" ]; then scene="$scene/scene.json"; fi
tools/deps.sh
tools/build.sh
echo "transformable: $scene: load and preprocess (the stages built so far; segmentation," >&2
echo "transformable: planning and export come with later issues)" >&2
./build/transformable prepare "$scene"
