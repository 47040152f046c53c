#!/usr/bin/env bash
# Makes the outputs that the web tests check: `transformable run` on each named scene into
# OUT_DIR/<name> at resolution 48. Exit status 1 of `run` (the animation is not collision-free)
# is accepted, since the outputs are then complete; any other failure, or a missing output, fails.
# Usage: run-scenes.sh TRANSFORMABLE SCENES_DIR OUT_DIR NAME...   (ctest's web_outputs calls it)
set -u
if [ $# -lt 4 ]; then
  echo "usage: run-scenes.sh TRANSFORMABLE SCENES_DIR OUT_DIR NAME..." >&2
  exit 2
fi
bin=$1 scenes=$2 out=$3
shift 3
status=0
for name in "$@"; do
  rm -rf "${out:?}/$name"
  "$bin" run "$scenes/$name/scene.json" --out "$out/$name" --force --resolution 48 --quiet
  rc=$?
  if [ $rc -gt 1 ]; then
    echo "run-scenes: $name: transformable run failed with exit status $rc" >&2
    status=1
    continue
  fi
  missing=0
  for file in report.json transformation.glb source.glb transformed.glb; do
    if [ ! -s "$out/$name/$file" ]; then
      echo "run-scenes: $name: $out/$name/$file is missing (run exited $rc)" >&2
      missing=1
      status=1
    fi
  done
  if [ $missing -eq 0 ]; then
    echo "run-scenes: $name: exit status $rc$([ $rc -eq 1 ] && echo ' (not collision-free; outputs complete)')"
  fi
done
exit $status
