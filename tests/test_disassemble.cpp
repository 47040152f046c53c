// Disassemble.h: ways out of a pose, on parts made of boxes whose ways out are known.
#include "Shapes.h"
#include "transformable/Disassemble.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <stdexcept>

using namespace transformable;

namespace {

// Boxes joined into one part's mesh (they must not overlap).
TriangleMesh boxes(const std::vector<std::pair<Vec3, Vec3>>& list) {
    TriangleMesh m;
    for (const auto& [lo, hi] : list) {
        const TriangleMesh b = shapes::box(lo, hi);
        const uint32_t base = uint32_t(m.vertices.size());
        m.vertices.insert(m.vertices.end(), b.vertices.begin(), b.vertices.end());
        for (auto t : b.triangles) m.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
    }
    return m;
}

// A cup open at +z: [0,1]^2 x [0,1], walls and bottom 0.1 thick, its boxes 0.01 apart (the
// Embree checker's inside test wants no faces shared).
std::vector<std::pair<Vec3, Vec3>> cupBoxes() {
    return {{Vec3(0, 0, 0), Vec3(1, 1, 0.1)},           {Vec3(0, 0, 0.11), Vec3(0.1, 1, 1)},
            {Vec3(0.9, 0, 0.11), Vec3(1, 1, 1)},        {Vec3(0.11, 0, 0.11), Vec3(0.89, 0.1, 1)},
            {Vec3(0.11, 0.9, 0.11), Vec3(0.89, 1, 1)}};
}
const std::pair<Vec3, Vec3> kCube{Vec3(0.2, 0.2, 0.2), Vec3(0.8, 0.8, 0.8)};
const std::pair<Vec3, Vec3> kLid{Vec3(0, 0, 1.05), Vec3(1, 1, 1.15)};

Box3 boxOf(const TriangleMesh& m) {
    Box3 b;
    for (const Vec3& v : m.vertices) b.extend(v);
    return b;
}

struct Parts {
    std::vector<TriangleMesh> meshes;
    std::vector<Box3> bounds;
    std::vector<RigidTransform> pose;
    explicit Parts(std::vector<TriangleMesh> m) : meshes(std::move(m)) {
        for (const auto& x : meshes) bounds.push_back(boxOf(x));
        pose.assign(meshes.size(), RigidTransform{});
    }
};

int directionOf(const DisassembleResult& r, const Vec3& d) {
    for (size_t k = 0; k < r.directions.size(); ++k)
        if (glm::length(r.directions[k] - glm::normalize(d)) < 1e-9) return int(k);
    return -1;
}

std::vector<int> freeWays(const DisassembleResult& r, int unit) {
    std::vector<int> ways;
    for (size_t k = 0; k < r.blockers[size_t(unit)].size(); ++k)
        if (r.blockers[size_t(unit)][k].empty()) ways.push_back(int(k));
    return ways;
}

}  // namespace

TEST(Disassemble, CubeInAnOpenCupLeavesUpwardsOnly) {
    const Parts p({boxes(cupBoxes()), boxes({kCube})});
    const auto checker = makeEmbreeChecker(p.meshes);
    DisassembleOptions o;
    o.step = 0.05;
    const DisassembleResult r = disassemble(*checker, p.pose, p.bounds, o);
    ASSERT_EQ(r.directions.size(), 26u);
    EXPECT_EQ(freeWays(r, 1), std::vector<int>{directionOf(r, Vec3(0, 0, 1))});
    EXPECT_EQ(freeWays(r, 0), std::vector<int>{directionOf(r, Vec3(0, 0, -1))});  // the cup slides off downwards
    EXPECT_EQ(r.blockers[1][size_t(directionOf(r, Vec3(1, 0, 1)))], std::vector<int>{0});
    EXPECT_TRUE(r.free());
    EXPECT_EQ(r.order.size(), 2u);
}

TEST(Disassemble, TheLidComesOffBeforeTheCube) {
    // The cup stays; the lid closes it, so the cube can leave only once the lid is gone.
    const Parts p({boxes(cupBoxes()), boxes({kCube}), boxes({kLid})});
    const auto checker = makeEmbreeChecker(p.meshes);
    DisassembleOptions o;
    o.step = 0.05;
    o.fixed = {1, 0, 0};
    const DisassembleResult r = disassemble(*checker, p.pose, p.bounds, o);
    EXPECT_TRUE(r.free());
    EXPECT_EQ(r.order, (std::vector<int>{2, 1}));
    EXPECT_EQ(r.way[1], directionOf(r, Vec3(0, 0, 1)));
    EXPECT_EQ(r.blockers[1][size_t(directionOf(r, Vec3(0, 0, 1)))], std::vector<int>{2});
    EXPECT_FALSE(r.leaves(1, {1, 1, 1}));
    EXPECT_TRUE(r.leaves(1, {1, 1, 0}));
    EXPECT_TRUE(r.leaves(2, {1, 1, 1}));
}

TEST(Disassemble, ACubeInAClosedBoxIsLocked) {
    std::vector<std::pair<Vec3, Vec3>> closed = cupBoxes();
    closed.push_back(kLid);  // the lid glued on: one part
    const Parts p({boxes(closed), boxes({kCube})});
    const auto checker = makeEmbreeChecker(p.meshes);
    DisassembleOptions o;
    o.step = 0.05;
    const DisassembleResult r = disassemble(*checker, p.pose, p.bounds, o);
    EXPECT_EQ(r.stuck, (std::vector<int>{0, 1}));  // neither leaves the other
    EXPECT_TRUE(r.order.empty());
    o.fixed = {1, 0};
    const DisassembleResult withBox = disassemble(*checker, p.pose, p.bounds, o);
    EXPECT_EQ(withBox.stuck, std::vector<int>{1});
    for (const auto& way : withBox.blockers[1]) EXPECT_EQ(way, std::vector<int>{0});
}

// disassembleParts asks the tree's rest pose, disassembleGroups its transformed pose: a cube
// shut in a box at rest is locked there with the box, one part at a time, and both are free
// where the cube's transform takes it out above the box. A cube beside the box at rest leaves.
TEST(Disassemble, PartsLockedAtRestAreFreeWhereTheirTransformsTakeThem) {
    std::vector<std::pair<Vec3, Vec3>> closed = cupBoxes();
    closed.push_back(kLid);
    const std::pair<Vec3, Vec3> base{Vec3(0, 0, -2), Vec3(1, 1, -1.9)};
    Skeleton sk;
    auto joint = [&](const char* name, Vec3 p) {
        sk.joints.push_back({name, p, Symmetry::Central, -1});
        return int(sk.joints.size()) - 1;
    };
    const int r = joint("root", Vec3(0.5, 0.5, -1.95)), e = joint("end", Vec3(0.9, 0.5, -1.95));
    const int pb = joint("box_pivot", Vec3(0.5, 0.5, -0.5)), tb = joint("box_tip", Vec3(0.5, 0.5, 0.5));
    const int pc = joint("cube_pivot", Vec3(0.5, 0.5, 0.3)), tc = joint("cube_tip", Vec3(0.5, 0.5, 0.5));
    sk.root = r;
    sk.bones = {{"base", r, e, false},   {"to_box", r, pb, true}, {"box", pb, tb, false},
                {"to_cube", r, pc, true}, {"cube", pc, tc, false}};
    RigidTransform up;
    up.translation = Vec3(0, 0, 2);
    const KinematicTree tree = buildKinematics(sk, {0, 2, 4}, {RigidTransform{}, RigidTransform{}, up});
    ASSERT_EQ(tree.parts.size(), 3u);
    ASSERT_EQ(tree.basePart, 0);
    DisassembleOptions o;
    o.step = 0.05;
    for (const bool inside : {true, false}) {
        SCOPED_TRACE(inside ? "in the box" : "beside it");
        const std::pair<Vec3, Vec3> cube =
            inside ? kCube : std::pair<Vec3, Vec3>{kCube.first + Vec3(2, 0, 0), kCube.second + Vec3(2, 0, 0)};
        const Parts p({boxes({base}), boxes(closed), boxes({cube})});
        const auto checker = makeEmbreeChecker(p.meshes);
        const DisassembleResult rest = disassembleParts(tree, *checker, p.bounds, o);
        ASSERT_EQ(rest.units.size(), 3u);
        EXPECT_TRUE(rest.turns);
        if (inside) {
            EXPECT_EQ(rest.stuck, (std::vector<int>{1, 2}));
            for (const auto& way : rest.blockers[2]) EXPECT_NE(std::find(way.begin(), way.end(), 1), way.end());
        } else {
            EXPECT_TRUE(rest.free());
            EXPECT_EQ(rest.order.size(), 2u);  // the base stays
        }
        const DisassembleResult transformed = disassembleGroups(tree, *checker, p.bounds, Vec3(1, 0, 0), o);
        EXPECT_TRUE(transformed.free());
    }
}

TEST(Disassemble, AMirrorPairLeavesAlongMirroredWays) {
    // Two cubes side by side, each in a pocket open away from the other (the left one's to -x,
    // the right one's to +x), a wall between them: moved the same way one of them is always
    // blocked; mirrored about x = 0, both leave outwards.
    const std::vector<std::pair<Vec3, Vec3>> pockets = {
        {Vec3(-0.09, -1, -1), Vec3(0.09, 1, 1)},  // the middle wall
        {Vec3(-1.5, -1, -1), Vec3(-0.1, 1, -0.8)},       {Vec3(-1.5, -1, 0.8), Vec3(-0.1, 1, 1)},
        {Vec3(-1.5, -1, -0.79), Vec3(-0.1, -0.8, 0.79)}, {Vec3(-1.5, 0.8, -0.79), Vec3(-0.1, 1, 0.79)},
        {Vec3(0.1, -1, -1), Vec3(1.5, 1, -0.8)},         {Vec3(0.1, -1, 0.8), Vec3(1.5, 1, 1)},
        {Vec3(0.1, -1, -0.79), Vec3(1.5, -0.8, 0.79)},   {Vec3(0.1, 0.8, -0.79), Vec3(1.5, 1, 0.79)}};
    const Parts p({boxes(pockets), boxes({{Vec3(-1.2, -0.5, -0.5), Vec3(-0.3, 0.5, 0.5)}}),
                   boxes({{Vec3(0.3, -0.5, -0.5), Vec3(1.2, 0.5, 0.5)}})});
    const auto checker = makeEmbreeChecker(p.meshes);
    const glm::dmat3 mirror(Vec3(-1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1));  // columns: x -> -x
    DisassembleOptions o;
    o.step = 0.05;
    o.fixed = {1, 0};
    o.units = {{{0}, {}, {}}, {{1, 2}, {glm::dmat3(1.0), mirror}, {}}};
    const DisassembleResult mirrored = disassemble(*checker, p.pose, p.bounds, o);
    EXPECT_TRUE(mirrored.free());
    EXPECT_EQ(freeWays(mirrored, 1), std::vector<int>{directionOf(mirrored, Vec3(-1, 0, 0))});
    o.units[1].reflect.clear();  // both the same way
    const DisassembleResult same = disassemble(*checker, p.pose, p.bounds, o);
    EXPECT_EQ(same.stuck, std::vector<int>{1});
}

TEST(Disassemble, ATurnAboutThePivotRunsIntoAPostOnOneSideOnly) {
    // A bar along x from its pivot at the origin, a post beside it on the +y side: turning
    // about +z swings the bar into the post, about -z away from it; 15 degrees falls short.
    const Parts p({boxes({{Vec3(0.45, 0.3, -0.05), Vec3(0.55, 0.4, 0.05)}}),
                   boxes({{Vec3(0.1, -0.05, -0.05), Vec3(1, 0.05, 0.05)}})});
    const auto checker = makeEmbreeChecker(p.meshes);
    DisassembleOptions o;
    o.step = 0.02;
    o.fixed = {1, 0};
    o.units = {{{0}, {}, {Vec3(0.5, 0.35, 0)}}, {{1}, {}, {Vec3(0.0)}}};
    const DisassembleResult r = disassemble(*checker, p.pose, p.bounds, o);
    ASSERT_TRUE(r.turns);
    ASSERT_EQ(r.blockers[1].size(), 52u);
    const size_t up = 26 + size_t(directionOf(r, Vec3(0, 0, 1))), down = 26 + size_t(directionOf(r, Vec3(0, 0, -1)));
    EXPECT_EQ(r.blockers[1][up], std::vector<int>{0});
    EXPECT_TRUE(r.blockers[1][down].empty());
    EXPECT_EQ(r.blockers[1][size_t(directionOf(r, Vec3(0, 1, 0)))], std::vector<int>{0});
    EXPECT_TRUE(r.blockers[1][size_t(directionOf(r, Vec3(0, -1, 0)))].empty());
    o.maxTurnDeg = 15.0;
    EXPECT_TRUE(disassemble(*checker, p.pose, p.bounds, o).blockers[1][up].empty());
    o.maxTurnDeg = 0.0;
    const DisassembleResult straight = disassemble(*checker, p.pose, p.bounds, o);
    EXPECT_FALSE(straight.turns);
    EXPECT_EQ(straight.blockers[1].size(), 26u);
}

TEST(Disassemble, TheSameOnOneAndTwoThreads) {
    const Parts p({boxes(cupBoxes()), boxes({kCube}), boxes({kLid})});
    const auto checker = makeEmbreeChecker(p.meshes);
    DisassembleOptions o;
    o.step = 0.03;
    DisassembleResult one, two;
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
        one = disassemble(*checker, p.pose, p.bounds, o);
    }
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
        two = disassemble(*checker, p.pose, p.bounds, o);
    }
    EXPECT_EQ(one.blockers, two.blockers);
    EXPECT_EQ(one.order, two.order);
    EXPECT_EQ(one.way, two.way);
    EXPECT_EQ(one.queries, two.queries);
}

TEST(Disassemble, MisuseThrows) {
    const Parts p({boxes(cupBoxes()), boxes({kCube})});
    const auto checker = makeEmbreeChecker(p.meshes);
    DisassembleOptions o;
    EXPECT_THROW(disassemble(*checker, p.pose, p.bounds, o), std::invalid_argument);  // no step
    o.step = 0.05;
    EXPECT_THROW(disassemble(*checker, {RigidTransform{}}, p.bounds, o), std::invalid_argument);
    o.units = {{{0, 1}, {}, {}}, {{1}, {}, {}}};  // part 1 twice
    EXPECT_THROW(disassemble(*checker, p.pose, p.bounds, o), std::invalid_argument);
    o.units = {{{0}, {}, {}}};  // part 1 in none
    EXPECT_THROW(disassemble(*checker, p.pose, p.bounds, o), std::invalid_argument);
    o.units.clear();
    o.maxTurnDeg = 270.0;
    EXPECT_THROW(disassemble(*checker, p.pose, p.bounds, o), std::invalid_argument);
}
