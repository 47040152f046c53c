#!/usr/bin/env bash
# Quick start: installs missing Debian packages, builds Release into build/,
# and runs the default scene (or the scene given) through the stages built so far.
set -euo pipefail
cd "$(dirname "$0")"
scene=${1:-scenes/car-robot/scene.json}
if [ -d "$scene" ]; then scene="$scene/scene.json"; fi
tools/deps.sh
tools/build.sh
name=$(basename "$(dirname "$scene")")
out="out/$name"
echo "transformable: $scene: load, preprocess and segment into $out (the stages built so far;" >&2
echo "transformable: motion planning, the animated glTF and the pictures come with later issues)" >&2
./build/transformable prepare "$scene"
./build/transformable segment "$scene" --out "$out" --force
echo "transformable: results in $out:" >&2
echo "  $out/report.json"
echo "  $out/skeleton.json"
echo "  $out/energy.csv"
echo "  $out/parts.vdb"
echo "  $out/parts/*.obj"
