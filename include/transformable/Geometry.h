// Geometry.h: the small geometric vocabulary shared by all stages.
//
// Vectors are GLM double vectors. A Box3 is an axis-aligned box (empty until extended);
// a Plane is a point and a unit normal, used as the sagittal (symmetry) plane.
#pragma once

#include <glm/common.hpp>
#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

namespace transformable {

using Vec3 = glm::dvec3;

struct Box3 {
    Vec3 min{std::numeric_limits<double>::infinity()};   // lower corner (inf when empty)
    Vec3 max{-std::numeric_limits<double>::infinity()};  // upper corner (-inf when empty)

    bool empty() const { return !(min.x <= max.x && min.y <= max.y && min.z <= max.z); }
    void extend(const Vec3& p) {
        min = Vec3(std::min(min.x, p.x), std::min(min.y, p.y), std::min(min.z, p.z));
        max = Vec3(std::max(max.x, p.x), std::max(max.y, p.y), std::max(max.z, p.z));
    }
    Vec3 centre() const { return 0.5 * (min + max); }
    Vec3 size() const { return empty() ? Vec3(0.0) : max - min; }
    double diagonal() const {
        const Vec3 s = size();
        return std::sqrt(s.x * s.x + s.y * s.y + s.z * s.z);
    }
    double volume() const {
        const Vec3 s = size();
        return s.x * s.y * s.z;
    }
    // Inside or on the boundary, with a relative tolerance of `eps` of the diagonal.
    bool contains(const Vec3& p, double eps = 0.0) const {
        const double t = eps == 0.0 ? 0.0 : eps * diagonal();  // (the diagonal's root is costly in hot loops)
        return p.x >= min.x - t && p.x <= max.x + t && p.y >= min.y - t && p.y <= max.y + t &&
               p.z >= min.z - t && p.z <= max.z + t;
    }
};

struct Plane {
    Vec3 point{0.0};              // a point on the plane
    Vec3 normal{1.0, 0.0, 0.0};   // unit normal; its positive side is the figure's left

    double signedDistance(const Vec3& p) const {
        const Vec3 d = p - point;
        return d.x * normal.x + d.y * normal.y + d.z * normal.z;
    }
    Vec3 mirror(const Vec3& p) const { return p - 2.0 * signedDistance(p) * normal; }
    Vec3 project(const Vec3& p) const { return p - signedDistance(p) * normal; }
};

inline bool isFinite(const Vec3& v) {
    return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

}  // namespace transformable

#include <glm/gtc/quaternion.hpp>
#include <glm/mat3x3.hpp>

namespace transformable {

// p -> rotation * p + translation.
struct RigidTransform {
    glm::dmat3 rotation{1.0};  // orthonormal
    Vec3 translation{0.0};

    Vec3 apply(const Vec3& p) const { return rotation * p + translation; }
    RigidTransform inverse() const {
        RigidTransform r;
        r.rotation = glm::transpose(rotation);
        r.translation = -(r.rotation * translation);
        return r;
    }
    RigidTransform then(const RigidTransform& next) const {  // next(this(p))
        RigidTransform r;
        r.rotation = next.rotation * rotation;
        r.translation = next.rotation * translation + next.translation;
        return r;
    }
    // Rotation by the unit quaternion (w, x, y, z) about the origin, then translation.
    static RigidTransform fromQuaternion(double w, double x, double y, double z, const Vec3& t) {
        RigidTransform r;
        r.rotation = glm::mat3_cast(glm::normalize(glm::dquat(w, x, y, z)));
        r.translation = t;
        return r;
    }
};

// Do boxes a and b share a point (touching counts; an empty box meets nothing)?
inline bool boxesOverlap(const Box3& a, const Box3& b) {
    return !(a.empty() || b.empty() || a.max.x < b.min.x || b.max.x < a.min.x || a.max.y < b.min.y ||
             b.max.y < a.min.y || a.max.z < b.min.z || b.max.z < a.min.z);
}

// The axis-aligned box around box `b` moved by `t` (empty stays empty).
inline Box3 transformedBox(const Box3& b, const RigidTransform& t) {
    Box3 r;
    if (b.empty()) return r;
    for (int c = 0; c < 8; ++c)
        r.extend(t.apply(Vec3(c & 1 ? b.max.x : b.min.x, c & 2 ? b.max.y : b.min.y, c & 4 ? b.max.z : b.min.z)));
    return r;
}

}  // namespace transformable
