#include "Shapes.h"
#include "transformable/Collision.h"
#include "transformable/PlanMotion.h"

#include <gtest/gtest.h>

using namespace transformable;

namespace {

const double kPi = std::acos(-1.0);

// A wall in the plane x = 0 with a slot 0.3 high (y) and 1.2 wide (z), and a peg 1.0 long
// (y) with a 0.2 x 0.2 section, on the left of the wall. It has to turn a quarter about x
// to pass, and it can only be off by a few degrees while in the slot.
struct PegAndSlot {
    std::unique_ptr<CollisionChecker> checker, recheck;
    JointProblem problem;
    Vec3 pivot{-0.8, 0.0, 0.0}, direction{1.0, 0.0, 0.0};

    PegAndSlot() {
        TriangleMesh wall = shapes::box(Vec3(-0.05, 0.15, -1.0), Vec3(0.05, 1.0, 1.0));
        wall.append(shapes::box(Vec3(-0.05, -1.0, -1.0), Vec3(0.05, -0.15, 1.0)));
        wall.append(shapes::box(Vec3(-0.05, -0.15, 0.6), Vec3(0.05, 0.15, 1.0)));
        wall.append(shapes::box(Vec3(-0.05, -0.15, -1.0), Vec3(0.05, 0.15, -0.6)));
        const TriangleMesh peg = shapes::box(Vec3(-0.9, -0.5, -0.1), Vec3(-0.7, 0.5, 0.1));
        checker = makeEmbreeChecker({wall, peg});
        // The independent re-check tolerates grazes shallower than the planner's edge-check
        // resolution (0.01 rad at the peg's 0.5 reach: 5 mm), as `check` tolerates a voxel.
        const double d = 0.005;
        recheck = makeEmbreeChecker({wall, shapes::box(Vec3(-0.9 + d, -0.5 + d, -0.1 + d), Vec3(-0.7 - d, 0.5 - d, 0.1 - d))});
        problem.goal.rotation = glm::dquat(std::cos(kPi / 4), std::sin(kPi / 4), 0, 0);
        problem.goal.length = 1.6;
        problem.maxLength = 1.6;
        problem.epsLength = 0.1;
        problem.valid = [this](const JointState& s) {
            return !checker->collide(0, RigidTransform{}, 1, jointTransform(pivot, direction, s));
        };
    }
    bool recheckValid(const JointState& s) const {
        return !recheck->collide(0, RigidTransform{}, 1, jointTransform(pivot, direction, s));
    }
};

}  // namespace

TEST(PlanMotion, StraightInterpolationThroughTheSlotCollides) {
    const PegAndSlot s;
    EXPECT_TRUE(s.problem.valid(s.problem.start));
    EXPECT_TRUE(s.problem.valid(s.problem.goal));
    EXPECT_FALSE(s.problem.valid(interpolate(s.problem.start, s.problem.goal, 0.5)));
}

TEST(PlanMotion, RrtBlossomPassesThePegThroughTheSlot) {
    const PegAndSlot s;
    int solved = 0;
    for (uint64_t seed = 1; seed <= 20; ++seed) {
        PlannerOptions o;
        o.seed = seed;
        o.maxIterations = 3000;
        const JointPlan plan = planJoint(s.problem, o);
        if (plan.status != PlanStatus::Solved) continue;
        ++solved;
        // Checked independently: the path, re-sampled at other points than the planner's edge
        // checks, never collides, and it runs from the start to the goal.
        ASSERT_GE(plan.path.size(), 2u);
        EXPECT_LT(stateDistance(plan.path.front(), s.problem.start, s.problem), 1e-9);
        EXPECT_LT(stateDistance(plan.path.back(), s.problem.goal, s.problem), 1e-9);
        for (size_t i = 0; i + 1 < plan.path.size(); ++i) {
            EXPECT_GE(glm::dot(plan.path[i].rotation, plan.path[i + 1].rotation), 0.0);  // one hemisphere
            for (int k = 0; k <= 50; ++k) {
                const JointState x = interpolate(plan.path[i], plan.path[i + 1], k / 50.0);
                EXPECT_TRUE(s.recheckValid(x)) << "seed " << seed << " segment " << i << " at " << k;
                EXPECT_GE(x.length, -1e-12);
                EXPECT_LE(x.length, s.problem.maxLength + 1e-12);
            }
        }
    }
    EXPECT_GE(solved, 19);
}

// No clock by default: a search that cannot succeed spends exactly its expansion budget, and
// the same seed repeats it check for check, so a plan does not depend on the machine's speed.
TEST(PlanMotion, BudgetIsExpansionsNotSeconds) {
    const PegAndSlot s;
    JointProblem walled = s.problem;
    walled.valid = [&](const JointState& x) {  // only a small neighbourhood of each end is free
        return stateDistance(x, s.problem.start, s.problem) < 0.6 || stateDistance(x, s.problem.goal, s.problem) < 0.6;
    };
    PlannerOptions o;
    EXPECT_EQ(o.timeLimitSeconds, 0.0);
    o.maxIterations = 150;
    const JointPlan a = planJoint(walled, o), b = planJoint(walled, o);
    EXPECT_NE(a.status, PlanStatus::Solved);
    EXPECT_EQ(a.iterations, 150);
    EXPECT_EQ(a.checks, b.checks);
    EXPECT_EQ(a.nodes, b.nodes);
    EXPECT_EQ(a.path.size(), b.path.size());
}

namespace {

// A 0.2 cube in a pocket open only at the top (+y): a floor, two side walls, a back wall
// and an end wall, each a gap of 0.01 from the cube. The joint's rod slides along +x, out
// through the end wall; the goal is 1.6 along it, in the open. The rod and turns alone
// cannot leave the pocket (the cube can tilt a few degrees at most); lifting it 0.25 can.
// `turn` turns the whole scene (pocket, cube, joint) about the origin, so that the way out,
// `up`, need not lie along an axis of the slide's steps.
struct CubeInPocket {
    std::unique_ptr<CollisionChecker> checker, recheck;
    JointProblem problem;
    Vec3 pivot{-0.8, 0.0, 0.0}, direction{1.0, 0.0, 0.0}, up{0.0, 1.0, 0.0};

    explicit CubeInPocket(const glm::dmat3& turn = glm::dmat3(1.0)) {
        pivot = turn * pivot;
        direction = turn * direction;
        up = turn * up;
        Affine a;
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) a.linear[size_t(r)][size_t(c)] = turn[c][r];
        auto turned = [&a](TriangleMesh m) {
            m.transform(a);
            return m;
        };
        const double g = 0.01;
        const double e = 0.001;  // the boxes stay apart, so that inside tests see one box at a time
        TriangleMesh pocket = shapes::box(Vec3(-1.0, -0.2, -0.2), Vec3(-0.6, -0.1 - g, 0.2));                   // floor
        pocket.append(shapes::box(Vec3(-1.0, -0.1 - g + e, 0.1 + g), Vec3(-0.6, 0.15, 0.2)));                  // side
        pocket.append(shapes::box(Vec3(-1.0, -0.1 - g + e, -0.2), Vec3(-0.6, 0.15, -0.1 - g)));                // side
        pocket.append(shapes::box(Vec3(-1.0, -0.1 - g + e, -0.1 - g + e), Vec3(-0.9 - g, 0.15, 0.1 + g - e)));  // back
        pocket.append(shapes::box(Vec3(-0.7 + g, -0.1 - g + e, -0.1 - g + e), Vec3(-0.6, 0.15, 0.1 + g - e)));  // end
        checker = makeEmbreeChecker({turned(pocket), turned(shapes::box(Vec3(-0.9, -0.1, -0.1), Vec3(-0.7, 0.1, 0.1)))});
        const double d = 0.004;  // the re-check's graze tolerance, below the planner's check steps
        recheck = makeEmbreeChecker(
            {turned(pocket), turned(shapes::box(Vec3(-0.9 + d, -0.1 + d, -0.1 + d), Vec3(-0.7 - d, 0.1 - d, 0.1 - d)))});
        problem.goal.length = 1.6;
        problem.maxLength = 1.6;
        problem.epsLength = 0.1;
        problem.checkLength = 0.005;
        problem.valid = [this](const JointState& s) {
            return !checker->collide(0, RigidTransform{}, 1, jointTransform(pivot, direction, s));
        };
    }
    bool recheckValid(const JointState& s) const {
        return !recheck->collide(0, RigidTransform{}, 1, jointTransform(pivot, direction, s));
    }
    // A solved plan checked independently: from the start to the goal, both with no slide,
    // within the slide's ball, and never colliding between the planner's own check points.
    // Returns how far along `up` it went (above 0.25: over the walls).
    double checkedRise(const JointPlan& plan, uint64_t seed) const {
        EXPECT_GE(plan.path.size(), 3u);
        if (plan.path.size() < 3) return 0.0;  // failed above; nothing to walk
        EXPECT_LT(stateDistance(plan.path.front(), problem.start, problem), 1e-9);
        EXPECT_LT(stateDistance(plan.path.back(), problem.goal, problem), 1e-9);
        double highest = 0.0;
        for (size_t i = 0; i + 1 < plan.path.size(); ++i)
            for (int k = 0; k <= 50; ++k) {
                const JointState x = interpolate(plan.path[i], plan.path[i + 1], k / 50.0);
                EXPECT_TRUE(recheckValid(x)) << "seed " << seed << " segment " << i << " at " << k;
                EXPECT_LE(glm::length(x.slide), problem.maxSlide + 1e-12);
                highest = std::max(highest, glm::dot(x.slide, up));
            }
        return highest;
    }
};

}  // namespace

TEST(PlanMotion, TheFreeSlideLiftsThePartOutOfItsPocket) {
    CubeInPocket s;
    EXPECT_TRUE(s.problem.valid(s.problem.start));
    EXPECT_TRUE(s.problem.valid(s.problem.goal));
    JointState lifted = s.problem.start;
    lifted.slide = Vec3(0.0, 0.26, 0.0);
    EXPECT_TRUE(s.problem.valid(lifted));  // the slide moves the part: above the walls
    EXPECT_EQ(jointTransform(s.pivot, s.direction, lifted).translation, Vec3(0.0, 0.26, 0.0));
    int rodSolved = 0, slideSolved = 0;
    for (uint64_t seed = 1; seed <= 8; ++seed) {
        PlannerOptions o;
        o.seed = seed;
        o.maxIterations = 600;
        s.problem.maxSlide = 0.0;
        const JointPlan rod = planJoint(s.problem, o);
        rodSolved += rod.status == PlanStatus::Solved;
        for (const JointState& x : rod.path) EXPECT_EQ(x.slide, Vec3(0.0));  // no slide without one
        s.problem.maxSlide = 0.3;
        const JointPlan plan = planJoint(s.problem, o);
        if (plan.status != PlanStatus::Solved) continue;
        ++slideSolved;
        EXPECT_GT(s.checkedRise(plan, seed), 0.24) << "seed " << seed;  // it left over the walls
    }
    EXPECT_EQ(rodSolved, 0);
    EXPECT_GE(slideSolved, 7);
}

// The same pocket turned so that its way out is the diagonal (1, 1, 1)/sqrt(3): every step
// of the slide along an axis (0.1, or 0.05 or 0.025 retried) strays 0.02 or more across it,
// twice the gap, so only a slide along a drawn direction (the pull towards the sample's
// slide), carried on straight (the push), leaves the pocket. Measured at this budget: axis
// steps alone solve it on 0 of the 8 seeds, with the pull on 4, with the pull and the push
// on 7.
TEST(PlanMotion, TheFreeSlidePullsThePartOutOfASlantedPocket) {
    const Vec3 diagonal = glm::normalize(Vec3(1.0, 1.0, 1.0));
    const Vec3 axis = glm::normalize(glm::cross(Vec3(0.0, 1.0, 0.0), diagonal));
    CubeInPocket s(glm::mat3_cast(glm::angleAxis(std::acos(diagonal.y), axis)));
    EXPECT_LT(glm::length(s.up - diagonal), 1e-12);
    EXPECT_TRUE(s.problem.valid(s.problem.start));
    EXPECT_TRUE(s.problem.valid(s.problem.goal));
    JointState lifted = s.problem.start;
    lifted.slide = 0.26 * s.up;
    EXPECT_TRUE(s.problem.valid(lifted));
    for (int k = 0; k < 3; ++k)
        for (double step : {0.1, 0.05, 0.025}) {  // an axis step from the start collides
            JointState x = s.problem.start;
            x.slide[k] = step;
            EXPECT_FALSE(s.problem.valid(x)) << k << " " << step;
        }
    int solved = 0;
    for (uint64_t seed = 1; seed <= 8; ++seed) {
        PlannerOptions o;
        o.seed = seed;
        o.maxIterations = 2000;
        s.problem.maxSlide = 0.3;
        const JointPlan plan = planJoint(s.problem, o);
        if (plan.status != PlanStatus::Solved) continue;
        ++solved;
        EXPECT_GT(s.checkedRise(plan, seed), 0.24) << "seed " << seed;
    }
    EXPECT_GE(solved, 6);
}
