#include "transformable/Pipeline.h"
#include "transformable/Prepare.h"

#include "Shapes.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

using namespace transformable;

namespace {

using shapes::box;

// A lopsided humanoid-ish skeleton: pairs not mirrored, central joints off the plane.
Skeleton lopsided(std::mt19937& rng) {
    std::uniform_real_distribution<double> jitter(-0.05, 0.05);
    Skeleton s;
    auto add = [&](const char* name, Vec3 p, Symmetry sym, int mirror) {
        Joint j;
        j.name = name;
        j.position = p + Vec3(jitter(rng), jitter(rng), jitter(rng));
        j.symmetry = sym;
        j.mirror = mirror;
        s.joints.push_back(j);
    };
    add("pelvis", Vec3(0, 1, 0), Symmetry::Central, -1);
    add("chest", Vec3(0, 1.5, 0), Symmetry::Central, -1);
    add("hip.L", Vec3(0.15, 0.95, 0), Symmetry::Left, 3);
    add("hip.R", Vec3(-0.12, 0.9, 0.02), Symmetry::Right, 2);
    add("knee.L", Vec3(0.15, 0.5, 0), Symmetry::Left, 5);
    add("knee.R", Vec3(-0.2, 0.45, 0.05), Symmetry::Right, 4);
    auto bone = [&](const char* name, int a, int b, bool v) {
        Bone x;
        x.name = name;
        x.from = a;
        x.to = b;
        x.isVirtual = v;
        s.bones.push_back(x);
    };
    bone("spine", 0, 1, false);
    bone("hips.L", 0, 2, true);
    bone("hips.R", 0, 3, true);
    bone("thigh.L", 2, 4, false);
    bone("thigh.R", 3, 5, false);
    s.validate("test");
    return s;
}

}  // namespace

TEST(Prepare, SymmetrizeMakesPairsMirrorExactAndCentralsPlanar) {
    std::mt19937 rng(3);
    for (int trial = 0; trial < 10; ++trial) {
        Skeleton s = lopsided(rng);
        Plane plane;
        plane.point = Vec3(0.3, 0, 0);
        plane.normal = glm::normalize(Vec3(1, 0.2, 0.1));
        const Skeleton before = s;
        symmetrize(s, plane);
        for (size_t i = 0; i < s.joints.size(); ++i) {
            const Joint& j = s.joints[i];
            if (j.symmetry == Symmetry::Central) {
                EXPECT_NEAR(plane.signedDistance(j.position), 0.0, 1e-12);
                // Central joint = midpoint of itself and its mirror image.
                const Vec3 want = 0.5 * (before.joints[i].position + plane.mirror(before.joints[i].position));
                EXPECT_LT(glm::length(j.position - want), 1e-12);
            } else {
                const Vec3 m = plane.mirror(s.joints[size_t(j.mirror)].position);
                EXPECT_LT(glm::length(j.position - m), 1e-12);
            }
            if (j.symmetry == Symmetry::Left) {
                const Vec3 want = 0.5 * (before.joints[i].position + plane.mirror(before.joints[size_t(j.mirror)].position));
                EXPECT_LT(glm::length(j.position - want), 1e-12);
            }
        }
    }
}

TEST(Prepare, EmbeddingPutsEveryJointInsideAndLeavesInsideJointsAlone) {
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(-3.0, 3.0);
    Box3 box;
    box.extend(Vec3(-1, 0, -0.5));
    box.extend(Vec3(1, 2, 0.5));
    for (int trial = 0; trial < 20; ++trial) {
        Skeleton s = lopsided(rng);
        for (auto& j : s.joints) j.position = Vec3(u(rng), u(rng) + 1, u(rng));
        Plane plane;
        symmetrize(s, plane);
        const Skeleton before = s;
        embed(s, box, box.centre());
        for (size_t i = 0; i < s.joints.size(); ++i) {
            EXPECT_TRUE(box.contains(s.joints[i].position)) << trial;
            const Joint& b = before.joints[i];
            const bool pairInside = box.contains(b.position) &&
                                    (b.mirror < 0 || box.contains(before.joints[size_t(b.mirror)].position));
            if (pairInside) {
                EXPECT_EQ(s.joints[i].position, b.position);
            }
            // Embedding scales towards the centre: the joint stays on its ray.
            const Vec3 d0 = b.position - box.centre(), d1 = s.joints[i].position - box.centre();
            EXPECT_LT(glm::length(glm::cross(d0, d1)), 1e-9 * (1 + glm::length(d0) * glm::length(d1)));
        }
        // Symmetry survives the embedding.
        for (const auto& j : s.joints) {
            if (j.mirror >= 0) {
                EXPECT_LT(glm::length(plane.mirror(j.position) - s.joints[size_t(j.mirror)].position), 1e-9);
            }
        }
    }
}

TEST(Prepare, ScaleIsDsOverDtAndCentresMeet) {
    std::mt19937 rng(9);
    const TriangleMesh source = box(Vec3(-2, 0, -1), Vec3(2, 1.5, 1));
    const TriangleMesh targetModel = box(Vec3(10, 10, 10), Vec3(10.4, 12, 10.3));
    const Skeleton target = lopsided(rng);
    // With a target model: Dt from the model.
    const PrepareResult r = prepare(source, target, &targetModel);
    EXPECT_DOUBLE_EQ(r.ds, source.bounds().diagonal());
    EXPECT_DOUBLE_EQ(r.dt, targetModel.bounds().diagonal());
    EXPECT_DOUBLE_EQ(r.scale, r.ds / r.dt);
    EXPECT_NEAR(r.targetModel.bounds().diagonal(), r.ds, 1e-9);
    EXPECT_LT(glm::length(r.targetModel.bounds().centre() - source.bounds().centre()), 1e-9);
    // Bone lengths scale by Ds/Dt (before symmetrization moves joints: compare a central bone).
    const double spine0 = target.boneLength(target.boneIndex("spine"));
    const Skeleton unsym = [&] {
        Skeleton t = target;
        for (auto& j : t.joints) j.position = r.targetTransform.apply(j.position);
        return t;
    }();
    EXPECT_NEAR(unsym.boneLength(unsym.boneIndex("spine")), spine0 * r.scale, 1e-9);
    // Without a model: Dt from the skeleton's joints.
    const PrepareResult s = prepare(source, target, nullptr);
    EXPECT_DOUBLE_EQ(s.dt, target.bounds().diagonal());
    EXPECT_DOUBLE_EQ(s.scale, s.ds / s.dt);
    for (const auto& j : s.embedded.joints) EXPECT_TRUE(s.sourceBounds.contains(j.position));
    for (const auto& j : s.target.joints) {
        if (j.symmetry == Symmetry::Central) {
            EXPECT_NEAR(s.plane.signedDistance(j.position), 0.0, 1e-12);
        }
    }
}

TEST(Prepare, TargetScaleSizesTheFigureAboutTheSameCentre) {
    std::mt19937 rng(13);
    const TriangleMesh source = box(Vec3(-2, 0, -1), Vec3(2, 1.5, 1));
    const TriangleMesh targetModel = box(Vec3(10, 10, 10), Vec3(10.4, 12, 10.3));
    const Skeleton target = lopsided(rng);
    PrepareOptions o;
    o.scale = 1.25;
    const PrepareResult plain = prepare(source, target, &targetModel);
    const PrepareResult big = prepare(source, target, &targetModel, o);
    EXPECT_DOUBLE_EQ(big.scale, 1.25 * big.ds / big.dt);
    EXPECT_NEAR(big.targetModel.bounds().diagonal(), 1.25 * plain.targetModel.bounds().diagonal(), 1e-9);
    // The figure grows about the source's centre: every model vertex moves 1.25 times as far from it.
    const Vec3 c = source.bounds().centre();
    ASSERT_EQ(big.targetModel.vertices.size(), plain.targetModel.vertices.size());
    for (size_t i = 0; i < big.targetModel.vertices.size(); ++i)
        EXPECT_LT(glm::length((big.targetModel.vertices[i] - c) - 1.25 * (plain.targetModel.vertices[i] - c)), 1e-9);
    // The skeleton goes with it (a central bone before symmetrization moves nothing).
    EXPECT_NEAR(big.target.boneLength(big.target.boneIndex("spine")),
                1.25 * plain.target.boneLength(plain.target.boneIndex("spine")), 1e-9);
    for (const auto& j : big.embedded.joints) EXPECT_TRUE(big.sourceBounds.contains(j.position));
    for (double bad : {0.0, -1.0, std::nan("")}) {
        o.scale = bad;
        EXPECT_THROW(prepare(source, target, &targetModel, o), std::invalid_argument);
    }
}

TEST(Prepare, RotationTurnsTheTargetAboutItsCentre) {
    std::mt19937 rng(11);
    const TriangleMesh source = box(Vec3(-1, -1, -1), Vec3(1, 1, 1));
    const TriangleMesh targetModel = box(Vec3(0, 0, 0), Vec3(4, 1, 1));  // long along X
    const Skeleton target = lopsided(rng);
    PrepareOptions o;
    o.rotateDeg = Vec3(0, 90, 0);
    const PrepareResult r = prepare(source, target, &targetModel, o);
    const Vec3 size = r.targetModel.bounds().size();
    EXPECT_NEAR(size.x, size.y, 1e-9);  // the long side now lies along Z
    EXPECT_GT(size.z, 3.9 * size.x);
    EXPECT_LT(glm::length(r.targetModel.bounds().centre() - source.bounds().centre()), 1e-9);
}

TEST(MemoryEstimate, GrowsWithTheCubeOfTheResolutionAndFitsWhereItSays) {
    namespace tf = transformable;
    const tf::TriangleMesh source = shapes::box(tf::Vec3(0, 0, 0), tf::Vec3(2, 1, 1));
    const tf::TriangleMesh target = shapes::sphere(tf::Vec3(0.5), 0.5, 64, 32);
    const tf::MemoryEstimate a = tf::estimateMemory(source, &target, 128), b = tf::estimateMemory(source, &target, 256);
    // Occupied: the box's 128 x 64 x 64 voxels and the sphere's, plus a surface layer.
    const double solid = 128.0 * 64 * 64 + 3.1416 / 6 * 64 * 64 * 64;
    EXPECT_GT(a.occupiedVoxels, solid);
    EXPECT_LT(a.occupiedVoxels, 1.3 * solid);
    EXPECT_NEAR((b.bytes - a.bytes) / (a.bytes - tf::estimateMemory(source, &target, 64).bytes), 8.0, 0.6);
    for (double budget : {0.5e9, 2e9, 8e9}) {
        const long long r = tf::fittingResolution(source, &target, budget, 2000);
        ASSERT_GE(r, 8);
        EXPECT_LE(tf::estimateMemory(source, &target, r).bytes, budget);
        EXPECT_GT(tf::estimateMemory(source, &target, r + 1).bytes, budget);
    }
    EXPECT_EQ(tf::fittingResolution(source, nullptr, 1e6, 128), 0);
    EXPECT_GT(tf::defaultMemoryBudget(), 1e8);
}
