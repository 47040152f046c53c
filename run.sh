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
echo "transformable: $scene: load, preprocess, segment, plan, export and check into $out" >&2
./build/transformable prepare "$scene"
status=0
./build/transformable run "$scene" --out "$out" --force || status=$?
if [ "$status" -eq 1 ]; then
  echo "transformable: the check found collisions in the animation (see check in $out/report.json)" >&2
elif [ "$status" -ne 0 ]; then
  exit "$status"
fi
echo "transformable: results in $out:" >&2
echo "  $out/report.json"
echo "  $out/transformation.glb"
echo "  $out/preview.png"
echo "  $out/viewer.html"
echo "transformable: also there: frames.png, masks.exr, source.glb, transformed.glb, skeleton.json," >&2
echo "transformable: energy.csv, parts.vdb and parts/*.obj" >&2
