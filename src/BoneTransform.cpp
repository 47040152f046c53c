#include "transformable/BoneTransform.h"

#include <cmath>
#include <stdexcept>

namespace transformable {

namespace {

glm::dmat3 frame(const Vec3& from, const Vec3& to, const Vec3& normal) {
    const Vec3 d = glm::normalize(to - from);
    Vec3 u = normal - glm::dot(normal, d) * d;
    if (glm::length(u) < 1e-6) {
        // The bone lies along the normal: take the world axis least parallel to it.
        const Vec3 ad = glm::abs(d);
        const Vec3 axis = ad.x <= ad.y && ad.x <= ad.z ? Vec3(1, 0, 0) : ad.y <= ad.z ? Vec3(0, 1, 0) : Vec3(0, 0, 1);
        u = axis - glm::dot(axis, d) * d;
    }
    u = glm::normalize(u);
    return glm::dmat3(d, u, glm::cross(d, u));  // columns
}

}  // namespace

RigidTransform boneTransform(const Vec3& sFrom, const Vec3& sTo, const Vec3& tFrom, const Vec3& tTo,
                             const Vec3& normal) {
    if (!(glm::length(sTo - sFrom) > 0.0) || !(glm::length(tTo - tFrom) > 0.0))
        throw std::invalid_argument("boneTransform: zero-length bone");
    RigidTransform r;
    r.rotation = frame(tFrom, tTo, normal) * glm::transpose(frame(sFrom, sTo, normal));
    r.translation = 0.5 * (tFrom + tTo) - r.rotation * (0.5 * (sFrom + sTo));
    return r;
}

std::vector<int> realBones(const Skeleton& s) {
    std::vector<int> r;
    for (size_t i = 0; i < s.bones.size(); ++i)
        if (!s.bones[i].isVirtual) r.push_back(int(i));
    return r;
}

std::vector<RigidTransform> partTransforms(const Skeleton& s, const Skeleton& t, const Vec3& normal) {
    if (s.bones.size() != t.bones.size()) throw std::invalid_argument("partTransforms: skeletons differ");
    std::vector<RigidTransform> r;
    for (int b : realBones(s)) {
        const Bone& bs = s.bones[size_t(b)];
        const Bone& bt = t.bones[size_t(b)];
        r.push_back(boneTransform(s.joints[size_t(bs.from)].position, s.joints[size_t(bs.to)].position,
                                  t.joints[size_t(bt.from)].position, t.joints[size_t(bt.to)].position, normal));
    }
    return r;
}

}  // namespace transformable
