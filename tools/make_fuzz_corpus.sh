#!/usr/bin/env bash
# Regenerates the fuzzers' seed corpus in tests/fuzz/: the scene and skeleton JSON files of
# scenes/, and small BVH files (hand-written, and the hierarchy of a CMU file with two frames).
# Usage: tools/make_fuzz_corpus.sh
set -euo pipefail
cd "$(dirname "$0")/.."
mkdir -p tests/fuzz/scene_json tests/fuzz/skeleton_json tests/fuzz/bvh
for s in scenes/*/scene.json; do cp "$s" "tests/fuzz/scene_json/$(basename "$(dirname "$s")").json"; done
for s in scenes/*/*.skeleton.json; do cp "$s" "tests/fuzz/skeleton_json/$(basename "$s")"; done
cat > tests/fuzz/bvh/small.bvh <<'BVH'
HIERARCHY
ROOT Hips
{
	OFFSET 0.00 0.00 0.00
	CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
	JOINT LeftUpLeg
	{
		OFFSET 1.0 -0.5 0.0
		CHANNELS 3 Zrotation Xrotation Yrotation
		End Site
		{
			OFFSET 0.0 -4.0 0.0
		}
	}
	JOINT RightUpLeg
	{
		OFFSET -1.0 -0.5 0.0
		CHANNELS 3 Zrotation Xrotation Yrotation
		End Site
		{
			OFFSET 0.0 -4.0 0.0
		}
	}
	JOINT Spine
	{
		OFFSET 0.0 1.0 0.0
		CHANNELS 3 Zrotation Xrotation Yrotation
		End Site
		{
			OFFSET 0.0 3.0 0.0
		}
	}
}
MOTION
Frames: 1
Frame Time: 0.033333
0 0 0 0 0 0 0 0 0 0 0 0 0 0 0
BVH
cmu=/usr/share/assimp/models/BVH/01_01.bvh
if [ -f "$cmu" ]; then
  channels=$(sed -n '/^MOTION/q;p' "$cmu" | grep -o 'CHANNELS [0-9]*' | awk '{s += $2} END {print s}')
  { sed -n '/^MOTION/q;p' "$cmu"
    printf 'MOTION\nFrames: 2\nFrame Time: 0.008333\n'
    for f in 1 2; do for ((i = 0; i < channels; ++i)); do printf '0 '; done; printf '\n'; done
  } | tr -d '\r' > tests/fuzz/bvh/cmu-01_01-hierarchy.bvh
fi
