// io/SkeletonIO.h: reading skeletons from skeleton JSON, BVH and rigged models.
//
// JSON: the format of docs/scene-format.md; "symmetry" may be given for every joint or for none (then
// joints are classified by name and mirror position, like imported ones). BVH: the rest
// pose from the OFFSETs; End Sites become end joints named "<joint>_end"; the MOTION
// section is checked for shape and otherwise ignored. Rigged models (glTF/GLB, FBX, DAE,
// ... through Assimp): the skinned bones' nodes and their rest positions. Imported joints
// that coincide with their parent are collapsed and classified by name and position.
// Every reader validates the result (Skeleton::validate) and throws InputError.
#pragma once

#include "transformable/Skeleton.h"

#include <nlohmann/json_fwd.hpp>

#include <iosfwd>
#include <string>
#include <vector>

namespace transformable::io {

struct SkeletonReadResult {
    Skeleton skeleton;
    std::string format;                 // "json", "bvh" or "rigged"
    std::vector<std::string> warnings;  // classification notes
};

SkeletonReadResult readSkeletonJson(std::istream& in, const std::string& name);
SkeletonReadResult readBvh(std::istream& in, const std::string& name);
SkeletonReadResult readRiggedSkeleton(const std::string& path);
// Chooses the reader by extension: .json, .bvh, anything else through Assimp.
SkeletonReadResult readSkeleton(const std::string& path);

// The skeleton in the JSON format of docs/scene-format.md.
nlohmann::json skeletonToJson(const Skeleton& skeleton);

}  // namespace transformable::io
