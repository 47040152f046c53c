// BoneTransform.h: the rigid motion of a part from its bone in S to its bone in T
// (docs/design.md decision 4).
//
// In: a bone of the optimized skeleton S and the same bone of the target T, and the
// sagittal normal. Out: the rotation mapping the frame (d, u, d x u) of the S-bone onto
// that of the T-bone (d the bone direction, u the sagittal normal made orthogonal to d, or
// another axis when d is parallel to it), then the translation taking the S-bone centre to
// the T-bone centre. Mirrored bones get mirrored transforms; parts are never scaled.
#pragma once

#include "transformable/Geometry.h"
#include "transformable/Skeleton.h"

#include <vector>

namespace transformable {

RigidTransform boneTransform(const Vec3& sFrom, const Vec3& sTo, const Vec3& tFrom, const Vec3& tTo,
                             const Vec3& sagittalNormal);

// One transform per real bone of S, in bone order; S and T share their bones.
std::vector<RigidTransform> partTransforms(const Skeleton& s, const Skeleton& t, const Vec3& sagittalNormal);

// The real bones' indices, in bone order (part i belongs to bone realBones(s)[i]).
std::vector<int> realBones(const Skeleton& s);

}  // namespace transformable
