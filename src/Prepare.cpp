#include "transformable/Prepare.h"

#include "transformable/Error.h"

#include <cmath>

namespace transformable {

void symmetrize(Skeleton& s, const Plane& plane) {
    for (auto& j : s.joints) {
        if (j.symmetry == Symmetry::Central) j.position = plane.project(j.position);
    }
    for (auto& j : s.joints) {
        if (j.symmetry != Symmetry::Left) continue;
        Joint& r = s.joints[size_t(j.mirror)];
        const Vec3 left = 0.5 * (j.position + plane.mirror(r.position));
        j.position = left;
        r.position = plane.mirror(left);
    }
}

size_t embed(Skeleton& s, const Box3& box, const Vec3& centre, double factor, int maxSteps) {
    if (!(factor > 0.0 && factor < 1.0)) throw std::invalid_argument("embed: factor must be in (0, 1)");
    size_t moved = 0;
    for (size_t i = 0; i < s.joints.size(); ++i) {
        Joint& j = s.joints[i];
        if (j.symmetry == Symmetry::Right) continue;  // moved with its left mirror
        Joint* m = j.symmetry == Symmetry::Left ? &s.joints[size_t(j.mirror)] : nullptr;
        auto inside = [&] { return box.contains(j.position) && (!m || box.contains(m->position)); };
        if (inside()) continue;
        int steps = 0;
        while (!inside() && steps < maxSteps) {
            j.position = factor * (j.position - centre) + centre;
            if (m) m->position = factor * (m->position - centre) + centre;
            ++steps;
        }
        if (!inside()) {
            // The centre itself may lie on the boundary of a flat box: snap the rest.
            j.position = glm::clamp(j.position, box.min, box.max);
            if (m) m->position = glm::clamp(m->position, box.min, box.max);
        }
        moved += m ? 2 : 1;
    }
    return moved;
}

PrepareResult prepare(const TriangleMesh& source, const Skeleton& target, const TriangleMesh* targetModel,
                      const PrepareOptions& o) {
    if (source.triangles.empty()) throw std::invalid_argument("prepare: empty source mesh");
    PrepareResult r;
    r.sourceBounds = source.bounds();
    r.ds = r.sourceBounds.diagonal();
    const bool hasModel = targetModel && !targetModel->triangles.empty();
    const Box3 targetBox = hasModel ? targetModel->bounds() : target.bounds();
    r.dt = targetBox.diagonal();
    if (!(r.ds > 0.0)) throw InputError(o.sourceName, "source model has a degenerate bounding box");
    if (!(r.dt > 0.0)) throw InputError(o.targetName, "target has a degenerate bounding box");
    if (!(o.scale > 0.0) || !std::isfinite(o.scale))
        throw std::invalid_argument("prepare: the target scale must be a positive finite number");
    r.scale = r.ds / r.dt * o.scale;

    // Scale about the target's centre, rotate about it, then move the rotated box's centre
    // onto the source's.
    const Vec3 c = targetBox.centre();
    Affine a = Affine::scaling(r.scale, c).then(Affine::rotationXYZDeg(o.rotateDeg, c));
    Box3 moved;
    if (hasModel) {
        for (const auto& t : targetModel->triangles)
            for (uint32_t v : t) moved.extend(a.apply(targetModel->vertices[v]));
    } else {
        for (const auto& j : target.joints) moved.extend(a.apply(j.position));
    }
    a = a.then(Affine::translationBy(r.sourceBounds.centre() - moved.centre()));
    r.targetTransform = a;

    r.plane.normal = o.planeNormalGiven ? glm::normalize(o.planeNormal) : Vec3(1.0, 0.0, 0.0);
    r.plane.point = o.planePointGiven ? o.planePoint : r.sourceBounds.centre();

    r.target = target;
    for (auto& j : r.target.joints) j.position = a.apply(j.position);
    symmetrize(r.target, r.plane);
    if (hasModel) {
        r.targetModel = *targetModel;
        r.targetModel.transform(a);
    }
    r.embedded = r.target;
    // The embedding centre is the source centre, kept on the plane so that symmetry holds.
    r.embeddedJoints = embed(r.embedded, r.sourceBounds, r.plane.project(r.sourceBounds.centre()), o.embedFactor,
                             o.maxEmbedSteps);
    return r;
}

}  // namespace transformable
