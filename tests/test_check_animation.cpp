// The check (CheckAnimation.h): every pair at every sample, both ends of every move included,
// nothing excused; and the part solids it probes, from the exported meshes.
#include "Shapes.h"
#include "transformable/CheckAnimation.h"
#include "transformable/ExtractParts.h"
#include "transformable/Objective.h"

#include <gtest/gtest.h>

using namespace transformable;

namespace {

RigidTransform shift(double x) { return RigidTransform::fromQuaternion(1, 0, 0, 0, Vec3(x, 0, 0)); }

// Box [0,2]x[0,1]x[0,1] cut into two cubes at x = 1, as voxels and as the exported meshes.
struct Split {
    Solid source;
    Labeling labeling;
    std::vector<TriangleMesh> meshes;
    std::vector<Vec3> pivots{Vec3(0.5), Vec3(1.5, 0.5, 0.5)};
};

Split splitBox() {
    Split s;
    VoxelizeOptions o;
    o.resolution = 48;
    s.source = voxelize(shapes::box(Vec3(0.0), Vec3(2, 1, 1)), o).solid;
    labelVoronoi(s.source, {Site{s.pivots[0], s.pivots[0]}, Site{s.pivots[1], s.pivots[1]}}, s.labeling);
    s.meshes = extractParts(s.source, s.labeling).meshes;
    return s;
}

// One move of part 1 from the source pose to `end`, over one second, keyframes at 10 fps.
struct Move {
    std::vector<double> times;
    std::vector<std::vector<RigidTransform>> poses;
};
Move moveTo(const std::function<double(double)>& x) {
    Move m;
    for (int k = 0; k <= 10; ++k) {
        m.times.push_back(0.1 * k);
        m.poses.push_back({RigidTransform{}, shift(x(0.1 * k))});
    }
    return m;
}

}  // namespace

// A pair that overlaps only where a move ends (the transformed pose) is a collision: the check
// used to let off every pair touching at a move's end.
TEST(Check, OverlapInTheEndPoseIsACollision) {
    const Split s = splitBox();
    const auto checker = makeCheckChecker(s.source, s.labeling);
    // Part 1 slides 0.3 into part 0 in the last tenth of a second only.
    const Move m = moveTo([](double t) { return t < 0.95 ? 0.0 : -0.3; });
    const CheckResult r = checkAnimation(m.times, m.poses, s.pivots, {{0.0, 1.0}}, *checker);
    EXPECT_FALSE(r.collisionFree);
    EXPECT_EQ(r.endCollisions, 1u);  // the last keyframe, where the move ends
    EXPECT_EQ(r.collisions, r.inPathCollisions + r.endCollisions);
    EXPECT_EQ(r.framesChecked, 10u * size_t(kCheckSettings.resampleFactor) + 1u);
    ASSERT_FALSE(r.first.empty());
    EXPECT_EQ(r.first.front().second, std::make_pair(0, 1));
}

// Passing through the other part and out the far side: collisions inside the move only; the
// poses it starts and ends in (touching across a face) are free.
TEST(Check, PassingThroughCollidesInsideTheMoveOnly) {
    const Split s = splitBox();
    const auto checker = makeCheckChecker(s.source, s.labeling);
    const Move m = moveTo([](double t) { return -2.0 * t; });
    const CheckResult r = checkAnimation(m.times, m.poses, s.pivots, {{0.0, 1.0}}, *checker);
    EXPECT_FALSE(r.collisionFree);
    EXPECT_GT(r.inPathCollisions, 0u);
    EXPECT_EQ(r.endCollisions, 0u);
    // Moving away is free at every sample.
    const Move away = moveTo([](double t) { return 0.5 * t; });
    EXPECT_TRUE(checkAnimation(away.times, away.poses, s.pivots, {{0.0, 1.0}}, *checker).collisionFree);
}

// The solids the check probes come from the exported meshes, on the source lattice: each part
// keeps its voxels (the meshes stop at the cut a kerf apart, so the face layer may go), the
// source pose is free, and they judge the two moves above as the labels do.
TEST(Check, PartSolidsFromTheMeshesMatchTheLabels) {
    const Split s = splitBox();
    const CheckSolids parts = voxelizeParts(s.meshes, s.source.lattice, false, {"a", "b"});
    ASSERT_EQ(parts.solids.size(), 2u);
    EXPECT_TRUE(parts.thin.empty());
    const std::vector<Solid> labels = partSolids(s.source, s.labeling);
    for (size_t p = 0; p < 2; ++p) {
        EXPECT_LE(parts.solids[p].volume(), labels[p].volume() * 1.001);
        EXPECT_GE(parts.solids[p].volume(), labels[p].volume() * 0.95);
        EXPECT_DOUBLE_EQ(parts.solids[p].lattice.h, s.source.lattice.h);
    }
    const auto meshes = makeCheckChecker(parts.solids);
    EXPECT_FALSE(meshes->collide(0, RigidTransform{}, 1, RigidTransform{}));
    const Move end = moveTo([](double t) { return t < 0.95 ? 0.0 : -0.3; });
    const Move through = moveTo([](double t) { return -2.0 * t; });
    EXPECT_EQ(checkAnimation(end.times, end.poses, s.pivots, {{0.0, 1.0}}, *meshes).endCollisions, 1u);
    EXPECT_FALSE(checkAnimation(through.times, through.poses, s.pivots, {{0.0, 1.0}}, *meshes).collisionFree);
    // A mesh of no volume is listed as thin, not an error.
    TriangleMesh flat = shapes::box(Vec3(0.0), Vec3(1.0, 1.0, 1e-6));
    const CheckSolids withFlat = voxelizeParts({s.meshes[0], flat}, s.source.lattice, false, {"a", "flat"});
    EXPECT_EQ(withFlat.thin, std::vector<int>{1});
    EXPECT_EQ(withFlat.solids[1].size(), 0u);
}
