// io/GltfIO.h: the animated transformation as glTF 2.0 binary (.glb), written with tinygltf.
//
// One node per part holding one single-primitive mesh in part-local coordinates (the node's
// origin at the part's pivot), TRS only; one animation clip named "transform" with LINEAR
// translation and rotation channels (unit XYZW quaternions kept in one hemisphere from key
// to key; input accessors with min and max); one colour per part; `extras` go into
// asset.extras (provenance). glTF is Y up in metres: when the source is Z up, `extras` carries
// "source_to_gltf", a row-major 3x3 rotation that writeGlb applies to every mesh, pivot and
// pose and that readGlbAnimation undoes, so readers get source coordinates back.
#pragma once

#include "transformable/Geometry.h"
#include "transformable/Mesh.h"

#include <nlohmann/json.hpp>

#include <array>
#include <string>
#include <vector>

namespace transformable::io {

struct GltfPart {
    std::string name;               // node, mesh and material name
    TriangleMesh mesh;              // in source coordinates
    Vec3 pivot{0.0};                // the node's origin (source coordinates)
    std::array<float, 4> colour{{0.8f, 0.8f, 0.8f, 1.0f}};  // linear RGBA
};

// `poses[k][p]` is part p's world transform at `times[k]`; empty times write a static model.
void writeGlb(const std::string& path, const std::vector<GltfPart>& parts, const std::vector<double>& times,
              const std::vector<std::vector<RigidTransform>>& poses, const nlohmann::json& extras);

struct GltfAnimation {
    std::vector<std::string> names;           // node names
    std::vector<Vec3> pivots;                 // node translations at rest (no animation applied)
    std::vector<double> times;                // the clip's keyframe times (shared by all channels)
    std::vector<std::vector<RigidTransform>> poses;  // [keyframe][node]: x -> R x + (T - R pivot)
};
// Reads the nodes and the first animation clip of a .glb written by writeGlb (one shared
// input accessor, LINEAR translation and rotation per node). Throws InputError.
GltfAnimation readGlbAnimation(const std::string& path);

// The rotation from a source whose up axis is `up` ("y" or "z") to glTF's Y up (row-major,
// as asset.extras.source_to_gltf holds it), and the same as a matrix.
std::array<std::array<double, 3>, 3> sourceToGltf(const std::string& up);
glm::dmat3 sourceToGltfMatrix(const std::string& up);
// A pose seen in the frame x -> C x: C P C^T (C a rotation).
RigidTransform inFrame(const RigidTransform& pose, const glm::dmat3& C);

// A distinct, deterministic colour for part i of n.
std::array<float, 4> partColour(size_t i);

}  // namespace transformable::io
