#include "transformable/BoneTransform.h"

#include <gtest/gtest.h>

#include <random>

using namespace transformable;

namespace {
double maxAbs(const glm::dmat3& m) {
    double r = 0;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) r = std::max(r, std::abs(m[i][j]));
    return r;
}
}  // namespace

TEST(BoneTransform, MapsBoneOntoBoneRigidlyAndMirrorsPairs) {
    std::mt19937 rng(2);
    std::uniform_real_distribution<double> u(-1, 1);
    const Vec3 n(1, 0, 0);
    Plane plane;  // x = 0
    for (int trial = 0; trial < 50; ++trial) {
        const Vec3 sa(u(rng), u(rng), u(rng)), sb(u(rng), u(rng), u(rng)), ta(u(rng), u(rng), u(rng)),
            tb(u(rng), u(rng), u(rng));
        const RigidTransform T = boneTransform(sa, sb, ta, tb, n);
        // Orthonormal, proper rotation.
        EXPECT_LT(maxAbs(glm::transpose(T.rotation) * T.rotation - glm::dmat3(1.0)), 1e-12);
        EXPECT_NEAR(glm::determinant(T.rotation), 1.0, 1e-12);
        // Centre to centre, direction to direction.
        EXPECT_LT(glm::length(T.apply(0.5 * (sa + sb)) - 0.5 * (ta + tb)), 1e-12);
        EXPECT_LT(glm::length(T.rotation * glm::normalize(sb - sa) - glm::normalize(tb - ta)), 1e-12);
        // The mirrored bone gets the mirrored transform: T' = M T M.
        const RigidTransform Tm =
            boneTransform(plane.mirror(sa), plane.mirror(sb), plane.mirror(ta), plane.mirror(tb), n);
        const Vec3 p(u(rng), u(rng), u(rng));
        EXPECT_LT(glm::length(Tm.apply(plane.mirror(p)) - plane.mirror(T.apply(p))), 1e-12);
    }
    // A bone along the normal still gets a valid frame.
    const RigidTransform A = boneTransform(Vec3(0.0), Vec3(1, 0, 0), Vec3(0.0), Vec3(0, 1, 0), n);
    EXPECT_NEAR(glm::determinant(A.rotation), 1.0, 1e-12);
    EXPECT_LT(glm::length(A.rotation * Vec3(1, 0, 0) - Vec3(0, 1, 0)), 1e-12);
}
