#include "Planners.h"
#include "Shapes.h"
#include "transformable/Collision.h"
#include "transformable/Voxelize.h"
#include "transformable/Animate.h"
#include "transformable/CheckAnimation.h"
#include "transformable/Kinematics.h"
#include "transformable/PlanOrder.h"
#include "transformable/Pipeline.h"
#include "transformable/Refine.h"
#include "transformable/Segment.h"
#include "transformable/io/SceneIO.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <numeric>
#include <random>

using namespace transformable;

namespace {

struct Segmented {
    PreparedScene scene;
    SegmentResult result;
    const Solid& source() const { return scene.source.solid; }
};

Segmented segmentScene(const std::string& name) {
    Scene sc = io::readScene(std::string(TRANSFORMABLE_SOURCE_DIR) + "/scenes/" + name + "/scene.json");
    sc.resolution = 40;
    Segmented s{prepareScene(sc), {}};
    SegmentInput si = s.scene.segmentInput();
    si.target = nullptr;
    SegmentOptions so;
    so.maxIterations = 400;
    s.result = segment(si, so);
    return s;
}

// The animation checked by an independent checker, every pair at every sample: each colliding
// sample is reported as a failure.
void expectFreeBy(const Animation& a, const KinematicTree& tree, const CollisionChecker& independent) {
    std::vector<Vec3> pivots;
    for (const auto& p : tree.parts) pivots.push_back(p.pivot);
    std::vector<std::pair<double, double>> windows;
    for (const auto& g : a.groups) windows.push_back({g.start, g.end});
    const CheckResult c = checkAnimation(a.times, a.poses, pivots, windows, independent);
    EXPECT_EQ(c.collisions, 0u);
    for (const auto& [t, pr] : c.first) ADD_FAILURE() << "at " << t << ": parts " << pr.first << " and " << pr.second;
}

// A skeleton of a base bone from `root` to `end` and, per part after it, a virtual bone from
// the root to its pivot and a real one from the pivot to its tip.
Skeleton baseAndParts(const Vec3& root, const Vec3& end, const std::vector<std::pair<Vec3, Vec3>>& pivotsAndTips) {
    Skeleton sk;
    auto joint = [&](const std::string& name, Vec3 p) {
        sk.joints.push_back({name, p, Symmetry::Central, -1});
        return int(sk.joints.size()) - 1;
    };
    const int r = joint("root", root), e = joint("end", end);
    sk.root = r;
    sk.bones.push_back({"base", r, e, false});
    for (size_t k = 0; k < pivotsAndTips.size(); ++k) {
        const std::string n = "p" + std::to_string(k + 1);
        const int pv = joint(n + "_pivot", pivotsAndTips[k].first), tp = joint(n + "_tip", pivotsAndTips[k].second);
        sk.bones.push_back({"to_" + n, r, pv, true});
        sk.bones.push_back({n, pv, tp, false});
    }
    return sk;
}

// A floor 2 long with two cups on it, at x = -0.6 and 0.6, their walls 0.5 high, and with
// `blockBetween` a block filling the floor between them.
TriangleMesh floorAndCups(bool blockBetween) {
    TriangleMesh cups = shapes::box(Vec3(-1.0, -0.1, -0.3), Vec3(1.0, 0.0, 0.3));
    if (blockBetween) cups.append(shapes::box(Vec3(-0.35, 0.0, -0.3), Vec3(0.35, 0.5, 0.3)));
    for (double cx : {-0.6, 0.6}) {
        cups.append(shapes::box(Vec3(cx - 0.2, 0.0, -0.3), Vec3(cx - 0.15, 0.5, 0.3)));
        cups.append(shapes::box(Vec3(cx + 0.15, 0.0, -0.3), Vec3(cx + 0.2, 0.5, 0.3)));
        cups.append(shapes::box(Vec3(cx - 0.15, 0.0, -0.3), Vec3(cx + 0.15, 0.5, -0.25)));
        cups.append(shapes::box(Vec3(cx - 0.15, 0.0, 0.25), Vec3(cx + 0.15, 0.5, 0.3)));
    }
    return cups;
}

// The detaching tests' small scenes: the meshes voxelized together at 64 (the planner's
// lattice), each part voxelized on its own as the check does, and a Voronoi labeling of
// `sites`, for level 1's costs only.
struct BoxScene {
    Solid solid;
    CheckSolids parts;
    Labeling labels;
};
BoxScene boxScene(const std::vector<TriangleMesh>& meshes, const std::vector<std::string>& names,
                  const std::vector<Site>& sites) {
    TriangleMesh all;
    for (const TriangleMesh& m : meshes) all.append(m);
    VoxelizeOptions vo;
    vo.resolution = 64;
    BoxScene b;
    b.solid = voxelize(all, vo).solid;
    b.parts = voxelizeParts(meshes, b.solid.lattice, false, names);
    labelVoronoi(b.solid, sites, b.labels);
    return b;
}

// Every group of `a` solved (each one that is not is a failure); the number detached.
size_t solvedAndDetached(const Animation& a) {
    size_t detached = 0;
    for (const auto& g : a.groups) {
        EXPECT_EQ(g.status, PlanStatus::Solved) << g.name;
        detached += g.detached;
    }
    return detached;
}

// The options of the detaching tests' small scenes (2.2 across): one attempt, a small
// budget, and the parts' boxes, which detaching needs.
AnimateOptions detachOptions(const Solid& solid, const CheckSolids& parts) {
    AnimateOptions o;
    o.ds = 2.2;
    o.voxelSize = solid.lattice.h;
    o.attempts = 1;
    o.planner.maxIterations = 300;
    for (const Solid& p : parts.solids) o.partBoxes.push_back(p.bounds);
    return o;
}

double bruteForce(int n, const std::vector<double>& cost, std::vector<int>& best) {
    std::vector<int> perm(static_cast<size_t>(n));
    std::iota(perm.begin(), perm.end(), 0);
    double bestCost = 1e300;
    do {
        unsigned long long v = 0;
        double c = 0;
        for (int g : perm) {
            v |= 1ull << g;
            c += cost[v];
        }
        if (c < bestCost) {
            bestCost = c;
            best = perm;
        }
    } while (std::next_permutation(perm.begin(), perm.end()));
    return bestCost;
}

}  // namespace

TEST(Kinematics, EndPosesAreTheSourceAndTheTransformedPose) {
    for (const char* scene : {"board-chair", "cylinder-toy", "car-robot"}) {
        SCOPED_TRACE(scene);
        const Segmented s = segmentScene(scene);
        const KinematicTree k = buildKinematics(s.result.skeleton, s.result.bones, s.result.transforms);
        ASSERT_EQ(k.parts.size(), s.result.bones.size());
        const unsigned long long all = (1ull << k.groups.size()) - 1;
        const std::vector<RigidTransform> start = k.pose(0), end = k.pose(all);
        std::mt19937 rng(1);
        std::uniform_real_distribution<double> u(-1, 1);
        for (size_t p = 0; p < k.parts.size(); ++p) {
            for (int t = 0; t < 5; ++t) {
                const Vec3 x(u(rng), u(rng), u(rng));
                EXPECT_LT(glm::length(start[p].apply(x) - x), 1e-9);
                EXPECT_LT(glm::length(end[p].apply(x) - s.result.transforms[p].apply(x)), 1e-9);
            }
            EXPECT_GE(k.parts[p].group, 0);
        }
        // Mirrored parts move in one group.
        const Skeleton& sk = s.result.skeleton;
        for (size_t p = 0; p < k.parts.size(); ++p) {
            const int m = sk.mirrorBone(s.result.bones[p]);
            const auto it = std::find(s.result.bones.begin(), s.result.bones.end(), m);
            ASSERT_NE(it, s.result.bones.end());
            EXPECT_EQ(k.parts[p].group, k.parts[size_t(it - s.result.bones.begin())].group);
        }
        // Half way, every joint is half way: applying the half state twice is not the end
        // state in general, but the rotation angle is halved.
        const JointState half = k.stateFor(0, 0.5), full = k.stateFor(0, 1.0);
        EXPECT_NEAR(2.0 * std::acos(std::min(1.0, std::abs(half.rotation.w))),
                    std::acos(std::min(1.0, std::abs(full.rotation.w))), 1e-9);
    }
}

TEST(PlanOrder, DijkstraFindsTheCheapestOrder) {
    // A hand-made table for three groups: moving group 2 first avoids the expensive nodes.
    const std::vector<double> table = {0, 5, 9, 7, 1, 8, 2, 0};  // node = bits (g0, g1, g2)
    const OrderResult r = planOrder(3, [&](unsigned long long v) { return table[v]; });
    EXPECT_EQ(r.order, (std::vector<int>{2, 1, 0}));  // 4 (1) -> 6 (2) -> 7 (0)
    EXPECT_DOUBLE_EQ(r.pathCost, 3.0);
    EXPECT_EQ(r.nodes, 8u);
    EXPECT_EQ(r.edges, 12u);
    // Random tables: the same cost as the best of all n! orders.
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(0, 10);
    for (int trial = 0; trial < 10; ++trial) {
        const int n = 3 + trial % 4;
        std::vector<double> cost(size_t(1) << n);
        for (auto& c : cost) c = u(rng);
        const OrderResult d = planOrder(n, [&](unsigned long long v) { return cost[v]; });
        std::vector<int> best;
        EXPECT_NEAR(d.pathCost, bruteForce(n, cost, best), 1e-9);
        std::vector<int> sorted = d.order;
        std::sort(sorted.begin(), sorted.end());
        std::vector<int> want(static_cast<size_t>(n));
        std::iota(want.begin(), want.end(), 0);
        EXPECT_EQ(sorted, want);
        EXPECT_EQ(d.edges, size_t(n) << (n - 1));
    }
}

TEST(PlanOrder, CarRobotLevelOneOnTheVolumeEngine) {
    const Segmented s = segmentScene("car-robot");
    const KinematicTree k = buildKinematics(s.result.skeleton, s.result.bones, s.result.transforms);
    const int n = int(k.groups.size());
    const OrderResult r = planOrder(n, [&](unsigned long long v) {
        return selfCollisionCost(s.source(), s.result.labeling, k, v);
    });
    EXPECT_EQ(r.nodes, size_t(1) << n);
    EXPECT_EQ(r.order.size(), size_t(n));
    EXPECT_EQ(r.nodeCost[0], 0.0);  // the parts partition the source: nothing overlaps
    // The path never costs more than moving the groups in index order.
    double naive = 0;
    unsigned long long v = 0;
    for (int g = 0; g < n; ++g) naive += r.nodeCost[v |= 1ull << g];
    EXPECT_LE(r.pathCost, naive + 1e-12);
}

// animate() plans the whole level 2 again with another seed while the check finds colliding
// samples, and keeps the attempt with the fewest (the first on ties, the first free one); it
// stops after an attempt whose transformed pose collides, which no plan can part.
TEST(Animate, CollidingPlansArePlannedAgainAndTheBestKept) {
    const Segmented s = segmentScene("car-robot");
    // The one-level design: its transformed pose overlaps, so one attempt only.
    {
        const KinematicTree tree = buildKinematics(s.result.skeleton, s.result.bones, s.result.transforms);
        const auto checker = makeCheckChecker(s.source(), s.result.labeling);
        const Animation a = animate(tree, *checker, s.source(), s.result.labeling, animateOptionsFor(s.scene, 1));
        ASSERT_FALSE(collidingPairs(*checker, a.poses.back()).empty()) << "the one-level car's transformed pose overlaps (docs/results.md)";
        EXPECT_EQ(a.attempts.size(), 1u);
        EXPECT_GT(a.check.collisions, 0u);
    }
    // A placed design (refine place) whose transformed pose is free by the check's test: the
    // figure 1.6 times the paper's size, placement variant 2 (measured), probed as the
    // pipeline probes it (its part meshes voxelized again).
    Scene fsc = s.scene.scene;
    fsc.target.scale = 1.6;
    fsc.placementVariant = 2;
    fsc.unlockTries = 0;
    fsc.annealing.maxIterations = 400;
    PrepareSceneOptions fpo;
    fpo.fidelity = false;
    const PreparedScene free = prepareScene(fsc, fpo);
    RunOptions fro;
    fro.plan = false;
    fro.parts = true;
    const RunResult design = runDesign(free, fro);
    const KinematicTree tree =
        buildKinematics(design.segmentation.skeleton, design.segmentation.bones, design.refined.transforms);
    const CheckSolids solids =
        voxelizeParts(design.parts.meshes, free.source.solid.lattice, design.refined.leftOut > 0, design.names);
    const auto checker = makeCheckChecker(solids.solids);
    const Solid& kept = design.refined.kept;
    const Labeling& labels = design.refined.labeling;
    std::vector<Vec3> pivots;
    for (const auto& p : tree.parts) pivots.push_back(p.pivot);
    auto independent = [&](const Animation& a) {
        std::vector<std::pair<double, double>> windows;
        for (const auto& g : a.groups) windows.push_back({g.start, g.end});
        return checkAnimation(a.times, a.poses, pivots, windows, *checker).collisions;
    };
    // A detour through a half turn about each joint, whatever the seed: every part swings
    // through its neighbours in every attempt, so all are planned and the one with the fewest
    // colliding samples is kept (the attempts differ where a move is slid or parked).
    const auto straight = testutil::halfTurnDetour;
    AnimateOptions ao = animateOptionsFor(free, 1);
    ao.planJointWith = straight;
    const Animation a = animate(tree, *checker, kept, labels, ao);
    ASSERT_TRUE(collidingPairs(*checker, a.poses.back()).empty()) << "the placed car's transformed pose is free";
    ASSERT_GT(a.attempts[0].collidingSamples, 0u) << "the straight moves collide";
    ASSERT_EQ(a.attempts.size(), size_t(ao.attempts));
    size_t fewestDetour = 0;
    for (size_t k = 0; k < a.attempts.size(); ++k) {
        EXPECT_GT(a.attempts[k].collidingSamples, 0u);
        if (a.attempts[k].collidingSamples < a.attempts[fewestDetour].collidingSamples) fewestDetour = k;
    }
    EXPECT_EQ(a.kept, int(fewestDetour));
    EXPECT_EQ(a.check.collisions, a.attempts[fewestDetour].collidingSamples);
    EXPECT_EQ(a.attempts[0].seed, 1u);
    EXPECT_NE(a.attempts[1].seed, a.attempts[0].seed);
    EXPECT_EQ(a.check.collisions, independent(a));

    // A planner that detours for half of its seeds: the attempts differ, and the run plans on
    // only after a colliding attempt.
    auto sometimes = [&](const JointProblem& p, const PlannerOptions& po) {
        return (po.seed >> 7) % 2 ? straight(p, po) : planJoint(p, po);
    };
    for (uint64_t seed : {1, 2}) {
        SCOPED_TRACE(seed);
        AnimateOptions o = animateOptionsFor(free, seed);
        o.planJointWith = sometimes;
        const Animation b = animate(tree, *checker, kept, labels, o);
        ASSERT_FALSE(b.attempts.empty());
        ASSERT_LE(b.attempts.size(), size_t(o.attempts));
        size_t fewest = b.attempts[0].collidingSamples;
        int first = 0;
        for (size_t k = 0; k < b.attempts.size(); ++k) {
            if (b.attempts[k].collidingSamples < fewest) fewest = b.attempts[k].collidingSamples, first = int(k);
            if (k + 1 < b.attempts.size()) {
                EXPECT_GT(b.attempts[k].collidingSamples, 0u) << "planned on after a free one";
            }
        }
        EXPECT_EQ(b.kept, first);
        EXPECT_EQ(b.check.collisions, fewest);
        EXPECT_EQ(independent(b), fewest);
        if (b.attempts.size() < size_t(o.attempts)) {
            EXPECT_EQ(fewest, 0u);
        }
        // One attempt only: the first plan, as before.
        o.attempts = 1;
        const Animation c = animate(tree, *checker, kept, labels, o);
        ASSERT_EQ(c.attempts.size(), 1u);
        EXPECT_EQ(c.attempts[0].collidingSamples, b.attempts[0].collidingSamples);
        EXPECT_EQ(c.attempts[0].unsolvedMoves, b.attempts[0].unsolvedMoves);
        EXPECT_EQ(c.attempts[0].seed, b.attempts[0].seed);
    }
}

// A move that the joint's rod alone does not solve is planned again with the free slide, and
// only such a move, first with a slide of 0.1 and then 0.3: a planner that fails every
// problem with a slide below 0.2 stands in for a rod and a narrow slide that cannot part the
// pieces, RRT-Blossom plans the rest. A group of several parts is split into its parts
// instead, each of them slid.
TEST(Animate, MovesTheRodDoesNotSolveArePlannedAgainWithTheFreeSlide) {
    const Segmented s = segmentScene("car-robot");
    const RefineResult placed = refineScene(s.scene, s.result, refineOptionsFor(RefinePreset::Place, 1.0));
    const KinematicTree tree = buildKinematics(s.result.skeleton, s.result.bones, placed.transforms);
    const auto checker = makeCheckChecker(placed.kept, placed.labeling);
    std::vector<double> slides;
    AnimateOptions o = animateOptionsFor(s.scene, 1);
    o.attempts = 1;
    EXPECT_EQ(o.maxSlide, 0.3);  // the scene's default: passes with 0.1, then 0.3
    o.planJointWith = [&](const JointProblem& p, const PlannerOptions& po) {
        slides.push_back(p.maxSlide);
        return p.maxSlide > 0.2 * s.scene.prepared.ds ? planJoint(p, po) : testutil::halfTurnDetour(p, po);
    };
    const Animation a = animate(tree, *checker, placed.kept, placed.labeling, o);
    ASSERT_FALSE(a.groups.empty());
    for (const auto& g : a.groups) {
        EXPECT_TRUE(g.slid) << g.name;  // the rod fails every move here
        EXPECT_TRUE(g.part >= 0 || tree.groups[size_t(g.group)].parts.size() == 1) << g.name << " slid together";
    }
    EXPECT_FALSE(a.split.empty());
    // Every problem with a slide has one of the schedule's slides and follows one with the
    // schedule's slide before it (none before the first), or its own plan again, when the
    // keyframes of a solved path collided.
    const double ds = s.scene.prepared.ds;
    size_t wide = 0;
    for (size_t k = 0; k < slides.size(); ++k)
        if (slides[k] > 0.0) {
            ASSERT_GT(k, 0u);
            const bool first = std::abs(slides[k] - 0.1 * ds) < 1e-12, second = std::abs(slides[k] - 0.3 * ds) < 1e-12;
            EXPECT_TRUE(first || second) << slides[k] / ds;
            if (first) {
                EXPECT_TRUE(slides[k - 1] == 0.0 || slides[k - 1] == slides[k]);
            }
            if (second) {
                EXPECT_TRUE(std::abs(slides[k - 1] - 0.1 * ds) < 1e-12 || slides[k - 1] == slides[k]);
            }
            wide += second;
        }
    EXPECT_GT(std::count_if(slides.begin(), slides.end(), [](double v) { return v > 0.0; }), 0);
    EXPECT_GT(wide, 0u);  // the planner here solves nothing below a slide of 0.2
    // With the slide off, no problem gets one and no move is marked.
    slides.clear();
    o.maxSlide = 0.0;
    const Animation b = animate(tree, *checker, placed.kept, placed.labeling, o);
    for (double v : slides) EXPECT_EQ(v, 0.0);
    for (const auto& g : b.groups) EXPECT_FALSE(g.slid) << g.name;
    // A slide ends at zero: both animations end at the design's transformed pose.
    const std::vector<RigidTransform> end = tree.pose(~0ull);
    for (size_t p = 0; p < end.size(); ++p) {
        EXPECT_LT(glm::length(a.poses.back()[p].translation - end[p].translation), 1e-9);
        EXPECT_LT(glm::length(b.poses.back()[p].translation - end[p].translation), 1e-9);
    }
}

// The slide passes: 0.1 Ds first (or max_slide, when smaller), then three times as wide, up
// to max_slide; the first pass is exactly 0.1, so its plans do not depend on max_slide.
TEST(Animate, TheSlideWidensByThreeUpToMaxSlide) {
    using internal::slideSchedule;
    EXPECT_TRUE(slideSchedule(0.0).empty());
    EXPECT_EQ(slideSchedule(0.05), std::vector<double>({0.05}));
    EXPECT_EQ(slideSchedule(0.1), std::vector<double>({0.1}));
    const std::vector<double> d = slideSchedule(0.3);
    ASSERT_EQ(d.size(), 2u);
    EXPECT_EQ(d[0], 0.1);
    EXPECT_EQ(d[1], 0.3);
    const std::vector<double> w = slideSchedule(1.0);
    ASSERT_EQ(w.size(), 4u);
    EXPECT_EQ(w[0], 0.1);
    EXPECT_DOUBLE_EQ(w[1], 0.3);
    EXPECT_DOUBLE_EQ(w[2], 0.9);
    EXPECT_EQ(w[3], 1.0);
    EXPECT_EQ(slideSchedule(0.25), std::vector<double>({0.1, 0.25}));
}

// Two cubes that swap places above a base slab, each hanging from its own joint half a unit
// above it: each one's goal is where the other rests, so the moves block each other, and
// moving them together (merged) would pass one through the other. One cube moves out of
// the way, the other goes, then the first: the animation is free, by the planner's voxel
// test and by an independent Embree test on the boxes, each shrunk by one and a half voxels
// (the probes peel a voxel off each part, so they let two parts overlap by about two voxels,
// more where a corner leads; measured: at one voxel each, seed 3 grazes in 30 samples).
TEST(Animate, CubesThatSwapPlacesParkOneOutOfTheWay) {
    const Vec3 a0(-0.1, 0.0, -0.4), a1(0.1, 0.2, -0.2), b0(-0.1, 0.0, 0.2), b1(0.1, 0.2, 0.4);
    const Vec3 base0(-0.1, -1.0, -0.7), base1(0.1, -0.8, 0.7);
    TriangleMesh mesh = shapes::box(base0, base1);
    mesh.append(shapes::box(a0, a1));
    mesh.append(shapes::box(b0, b1));
    VoxelizeOptions vo;
    vo.resolution = 56;
    const Solid solid = voxelize(mesh, vo).solid;
    Labeling labels;
    labelVoronoi(solid,
                 {{Vec3(0, -0.9, -0.7), Vec3(0, -0.9, 0.7)}, {Vec3(0, 0.1, -0.3), Vec3(0, 0.1, -0.3)},
                  {Vec3(0, 0.1, 0.3), Vec3(0, 0.1, 0.3)}},
                 labels);
    ASSERT_EQ(labels.labels(), 3u);
    for (size_t l = 0; l < 3; ++l) EXPECT_GT(labels.weight[l], 0u);

    Skeleton sk;
    auto joint = [&](const char* name, Vec3 p) {
        sk.joints.push_back({name, p, Symmetry::Central, -1});
        return int(sk.joints.size()) - 1;
    };
    const int r = joint("root", Vec3(0, -0.9, -0.7)), e = joint("end", Vec3(0, -0.9, 0.7));
    const int pa = joint("a_pivot", Vec3(0, 0.6, -0.3)), ta = joint("a_tip", Vec3(0, 0.1, -0.3));
    const int pb = joint("b_pivot", Vec3(0, 0.6, 0.3)), tb = joint("b_tip", Vec3(0, 0.1, 0.3));
    sk.root = r;
    sk.bones = {{"base", r, e, false}, {"to_a", r, pa, true}, {"a", pa, ta, false}, {"to_b", r, pb, true}, {"b", pb, tb, false}};
    RigidTransform toB, toA;
    toB.translation = Vec3(0, 0, 0.6);
    toA.translation = Vec3(0, 0, -0.6);
    const KinematicTree tree = buildKinematics(sk, {0, 2, 4}, {RigidTransform{}, toB, toA});
    ASSERT_EQ(tree.groups.size(), 3u);

    const auto checker = makeCheckChecker(solid, labels);
    // Each cube's goal overlaps the other cube at rest; the transformed pose is free.
    EXPECT_FALSE(collidingPairs(*checker, tree.pose(1ull << tree.parts[1].group)).empty());
    EXPECT_FALSE(collidingPairs(*checker, tree.pose(1ull << tree.parts[2].group)).empty());
    EXPECT_TRUE(collidingPairs(*checker, tree.pose(~0ull)).empty());

    const Vec3 shrink(1.5 * solid.lattice.h);
    const auto embree = makeEmbreeChecker({shapes::box(base0 + shrink, base1 - shrink), shapes::box(a0 + shrink, a1 - shrink),
                                           shapes::box(b0 + shrink, b1 - shrink)});
    const std::vector<RigidTransform> end = tree.pose(~0ull);
    for (uint64_t seed = 1; seed <= 5; ++seed) {
        SCOPED_TRACE(seed);
        AnimateOptions o;
        o.ds = 1.6;
        o.voxelSize = solid.lattice.h;
        o.attempts = 1;
        o.planner.seed = seed;
        const Animation a = animate(tree, *checker, solid, labels, o);
        // The base's move (straight), a cube out of the way, the other cube, the first one home.
        ASSERT_EQ(a.groups.size(), 4u);
        size_t parked = 0;
        for (const auto& g : a.groups) {
            parked += g.parked;
            EXPECT_EQ(g.status, PlanStatus::Solved) << g.name;
        }
        EXPECT_EQ(parked, 1u);
        EXPECT_TRUE(a.groups[1].parked);
        EXPECT_EQ(a.groups[1].group, a.groups[3].group);  // out, then home
        EXPECT_EQ(a.check.collisions, 0u);
        for (size_t p = 0; p < end.size(); ++p)
            EXPECT_LT(glm::length(a.poses.back()[p].translation - end[p].translation), 1e-9) << p;
        expectFreeBy(a, tree, *embree);
    }
}

// A mirrored pair whose transforms are not exact mirror images (placed parts snapped to whole
// voxels about a plane through a row of voxel centres) still ends at the design's pose: the
// right part follows its leader mirrored and is carried the rest of the way to its own goal.
TEST(Animate, MirrorPartnersEndAtTheirOwnTransforms) {
    const Segmented s = segmentScene("car-robot");
    struct Nothing : CollisionChecker {
        size_t n;
        explicit Nothing(size_t k) : n(k) {}
        size_t parts() const override { return n; }
        bool collide(int, const RigidTransform&, int, const RigidTransform&) const override { return false; }
    };
    const Skeleton& S = s.result.skeleton;
    std::vector<RigidTransform> T = s.result.transforms;
    int moved = 0;
    const double h = s.scene.source.solid.lattice.h;
    for (size_t i = 0; i < T.size(); ++i) {
        const int b = s.result.bones[i];
        if (S.mirrorBone(b) == b || S.joints[size_t(S.bones[size_t(b)].to)].symmetry != Symmetry::Right) continue;
        // Off its mirror image by a little translation (0.4 voxels) and a small turn (2 degrees).
        const RigidTransform off = RigidTransform::fromQuaternion(std::cos(0.0175), std::sin(0.0175), 0.0, 0.0,
                                                                  Vec3(0.4 * h, -0.3 * h, 0.2 * h));
        T[i] = T[i].then(off);
        ++moved;
    }
    ASSERT_GT(moved, 0) << "the car has right-side parts";
    const KinematicTree tree = buildKinematics(S, s.result.bones, T);
    const Nothing checker(T.size());
    AnimateOptions o = animateOptionsFor(s.scene, 1);
    o.attempts = 1;
    const Animation a = animate(tree, checker, s.source(), s.result.labeling, o);
    const std::vector<RigidTransform>& end = a.poses.back();
    const Box3& box = s.scene.source.solid.bounds;
    for (size_t p = 0; p < T.size(); ++p)
        for (int c = 0; c < 8; ++c) {
            const Vec3 x(c & 1 ? box.max.x : box.min.x, c & 2 ? box.max.y : box.min.y, c & 4 ? box.max.z : box.min.z);
            EXPECT_LT(glm::length(end[p].apply(x) - T[p].apply(x)), 1e-6 * h) << "part " << p;
        }
}

// A cube in a deep cup whose goal is in another cup: its joint turns it about its own centre
// and slides it straight through both cups' walls, and no free slide is allowed, so no joint
// plan solves the move. Detached, it comes off upwards, goes round the base and comes down
// into the other cup; an independent checker finds the whole animation free. Without
// detaching the move stays unsolved and collides.
TEST(Animate, APartNoJointPlanMovesComesOffAndGoesRound) {
    std::vector<TriangleMesh> meshes(2);
    meshes[0] = floorAndCups(false);
    meshes[1] = shapes::box(Vec3(-0.7, 0.03, -0.1), Vec3(-0.5, 0.23, 0.1));
    const BoxScene scene = boxScene(meshes, {"cups", "cube"},
                                    {{Vec3(-1, -0.05, 0), Vec3(1, -0.05, 0)}, {Vec3(-0.6, 0.13, 0), Vec3(-0.6, 0.13, 0)}});
    ASSERT_TRUE(scene.parts.thin.empty());
    const Solid& solid = scene.solid;
    const CheckSolids& parts = scene.parts;
    const Labeling& labels = scene.labels;

    const Skeleton sk = baseAndParts(Vec3(-1, -0.05, 0), Vec3(1, -0.05, 0), {{Vec3(-0.6, 0.13, 0), Vec3(-0.6, 0.2, 0)}});
    RigidTransform across;
    across.translation = Vec3(1.2, 0, 0);
    const KinematicTree tree = buildKinematics(sk, {0, 2}, {RigidTransform{}, across});
    ASSERT_EQ(tree.groups.size(), 2u);
    const auto checker = makeCheckChecker(parts.solids);
    EXPECT_TRUE(collidingPairs(*checker, tree.pose(0)).empty());
    EXPECT_TRUE(collidingPairs(*checker, tree.pose(~0ull)).empty());

    const auto embree = makeEmbreeChecker(meshes);
    const std::vector<RigidTransform> end = tree.pose(~0ull);
    AnimateOptions o = detachOptions(solid, parts);
    o.maxSlide = 0.0;
    for (uint64_t seed = 1; seed <= 3; ++seed) {
        SCOPED_TRACE(seed);
        o.planner.seed = seed;
        o.detach = true;
        const Animation a = animate(tree, *checker, solid, labels, o);
        EXPECT_EQ(solvedAndDetached(a), 1u);
        EXPECT_EQ(a.check.collisions, 0u);
        for (size_t p = 0; p < end.size(); ++p)
            EXPECT_LT(glm::length(a.poses.back()[p].translation - end[p].translation), 1e-9) << p;
        // It went over the walls: the cube's lowest point rose above them.
        double highest = -1e9;
        for (const auto& pose : a.poses) highest = std::max(highest, pose[1].apply(Vec3(-0.6, 0.03, 0)).y);
        EXPECT_GT(highest, 0.5);
        expectFreeBy(a, tree, *embree);

        o.detach = false;
        const Animation b = animate(tree, *checker, solid, labels, o);
        size_t unsolved = 0;
        for (const auto& g : b.groups) {
            unsolved += g.status != PlanStatus::Solved;
            EXPECT_FALSE(g.detached);
        }
        EXPECT_EQ(unsolved, 1u);
        EXPECT_GT(b.check.collisions, 0u);
    }
}

// The same cube, with a bar (a third part, which does not move) high over its cup: the
// cube's shortest way out is straight up, clear of every box once above the walls, but the
// bar lies further up that line. The way off the model turns aside there (it goes on only
// where every step stays clear of the others' boxes); before, it went on up through the bar,
// and the move stayed unsolved with its baked keyframes colliding (the sized car's right
// thigh at seed 4, docs/design.md decision 20). An independent checker finds it free.
TEST(Animate, AWayOffTheModelTurnsAsideFromWhatLiesFurtherOn) {
    std::vector<TriangleMesh> meshes(3);
    meshes[0] = floorAndCups(false);
    meshes[1] = shapes::box(Vec3(-0.7, 0.03, -0.1), Vec3(-0.5, 0.23, 0.1));
    meshes[2] = shapes::box(Vec3(-0.8, 0.9, -0.3), Vec3(-0.4, 1.0, 0.3));
    const BoxScene scene = boxScene(meshes, {"cups", "cube", "bar"},
                                    {{Vec3(-1, -0.05, 0), Vec3(1, -0.05, 0)},
                                     {Vec3(-0.6, 0.13, 0), Vec3(-0.6, 0.13, 0)},
                                     {Vec3(-0.6, 0.95, 0), Vec3(-0.6, 0.95, 0)}});
    ASSERT_TRUE(scene.parts.thin.empty());
    const Skeleton sk = baseAndParts(Vec3(-1, -0.05, 0), Vec3(1, -0.05, 0),
                                     {{Vec3(-0.6, 0.13, 0), Vec3(-0.6, 0.2, 0)}, {Vec3(-0.6, 0.95, 0), Vec3(-0.5, 0.95, 0)}});
    RigidTransform across;
    across.translation = Vec3(1.2, 0, 0);
    const KinematicTree tree = buildKinematics(sk, {0, 2, 4}, {RigidTransform{}, across, RigidTransform{}});
    const auto checker = makeCheckChecker(scene.parts.solids);
    ASSERT_TRUE(collidingPairs(*checker, tree.pose(0)).empty());
    ASSERT_TRUE(collidingPairs(*checker, tree.pose(~0ull)).empty());
    const auto embree = makeEmbreeChecker(meshes);
    AnimateOptions o = detachOptions(scene.solid, scene.parts);
    o.maxSlide = 0.0;
    std::vector<std::string> lines;
    o.log = [&lines](const std::string& line) { lines.push_back(line); };
    for (uint64_t seed = 1; seed <= 3; ++seed) {
        SCOPED_TRACE(seed);
        o.planner.seed = seed;
        lines.clear();
        const Animation a = animate(tree, *checker, scene.solid, scene.labels, o);
        EXPECT_EQ(solvedAndDetached(a), 1u);
        EXPECT_EQ(a.check.collisions, 0u);
        // It left straight up, as the shortest way out is.
        bool up = false;
        for (const std::string& l : lines)
            up = up || (l.find("detached, out") != std::string::npos && l.find("along (0.00, 1.00, 0.00)") != std::string::npos);
        EXPECT_TRUE(up);
        expectFreeBy(a, tree, *embree);
    }
}

// Two cubes in deep cups, each one's goal in the other's cup, a block between the cups: each
// waits for the other, and no state of a cube's joint is free to park it in (its rod runs
// through the cups and the block), so one cube is parked off the model, detached, while the
// other crosses, then comes back to its goal. An independent checker finds it all free.
TEST(Animate, CubesThatSwapCupsParkOneOffTheModel) {
    std::vector<TriangleMesh> meshes(3);
    meshes[0] = floorAndCups(true);
    meshes[1] = shapes::box(Vec3(-0.7, 0.03, -0.1), Vec3(-0.5, 0.23, 0.1));
    meshes[2] = shapes::box(Vec3(0.5, 0.03, -0.1), Vec3(0.7, 0.23, 0.1));
    const BoxScene scene = boxScene(meshes, {"cups", "a", "b"},
                                    {{Vec3(-1, -0.05, 0), Vec3(1, -0.05, 0)}, {Vec3(-0.6, 0.13, 0), Vec3(-0.6, 0.13, 0)}, {Vec3(0.6, 0.13, 0), Vec3(0.6, 0.13, 0)}});
    ASSERT_TRUE(scene.parts.thin.empty());
    const Solid& solid = scene.solid;
    const CheckSolids& parts = scene.parts;
    const Labeling& labels = scene.labels;

    const Skeleton sk = baseAndParts(Vec3(-1, -0.05, 0), Vec3(1, -0.05, 0),
                                     {{Vec3(-0.6, 0.13, 0), Vec3(-0.6, 0.2, 0)}, {Vec3(0.6, 0.13, 0), Vec3(0.6, 0.2, 0)}});
    RigidTransform toB, toA;
    toB.translation = Vec3(1.2, 0, 0);
    toA.translation = Vec3(-1.2, 0, 0);
    const KinematicTree tree = buildKinematics(sk, {0, 2, 4}, {RigidTransform{}, toB, toA});
    ASSERT_EQ(tree.groups.size(), 3u);
    const auto checker = makeCheckChecker(parts.solids);
    EXPECT_TRUE(collidingPairs(*checker, tree.pose(0)).empty());
    EXPECT_TRUE(collidingPairs(*checker, tree.pose(~0ull)).empty());
    EXPECT_FALSE(collidingPairs(*checker, tree.pose(1ull << tree.parts[1].group)).empty());

    const auto embree = makeEmbreeChecker(meshes);
    const std::vector<RigidTransform> end = tree.pose(~0ull);
    AnimateOptions o = detachOptions(solid, parts);
    o.maxSlide = 0.0;
    for (uint64_t seed = 1; seed <= 3; ++seed) {
        SCOPED_TRACE(seed);
        o.planner.seed = seed;
        const Animation a = animate(tree, *checker, solid, labels, o);
        size_t offModel = 0;
        for (const auto& g : a.groups) {
            EXPECT_EQ(g.status, PlanStatus::Solved) << g.name;
            offModel += g.parked && g.detached;
        }
        EXPECT_EQ(offModel, 1u);
        EXPECT_EQ(a.check.collisions, 0u);
        for (size_t p = 0; p < end.size(); ++p)
            EXPECT_LT(glm::length(a.poses.back()[p].translation - end[p].translation), 1e-9) << p;
        expectFreeBy(a, tree, *embree);
    }
}

// A cube under a lid (an upturned box on the floor, a part of its own that stays where it is):
// no way takes the cube out while the lid is there, so the lid is taken off the model,
// detached, the cube moves on its joint, and the lid comes back. An independent checker finds
// it all free.
TEST(Animate, APartShutInIsFreedByTakingTheLidOff) {
    std::vector<TriangleMesh> meshes(3);
    meshes[0] = shapes::box(Vec3(-1.0, -0.1, -0.3), Vec3(1.0, 0.0, 0.3));
    TriangleMesh& lid = meshes[1];
    lid = shapes::box(Vec3(-0.6, 0.35, -0.2), Vec3(-0.2, 0.4, 0.2));  // the walls overlap the top, no face shared
    lid.append(shapes::box(Vec3(-0.6, 0.02, -0.2), Vec3(-0.55, 0.37, 0.2)));
    lid.append(shapes::box(Vec3(-0.25, 0.02, -0.2), Vec3(-0.2, 0.37, 0.2)));
    lid.append(shapes::box(Vec3(-0.57, 0.02, -0.2), Vec3(-0.23, 0.37, -0.15)));
    lid.append(shapes::box(Vec3(-0.57, 0.02, 0.15), Vec3(-0.23, 0.37, 0.2)));
    meshes[2] = shapes::box(Vec3(-0.5, 0.03, -0.1), Vec3(-0.3, 0.23, 0.1));
    const BoxScene scene = boxScene(meshes, {"floor", "lid", "cube"},
                                    {{Vec3(-1, -0.05, 0), Vec3(1, -0.05, 0)}, {Vec3(-0.4, 0.37, 0), Vec3(-0.4, 0.37, 0)}, {Vec3(-0.4, 0.13, 0), Vec3(-0.4, 0.13, 0)}});
    ASSERT_TRUE(scene.parts.thin.empty());
    const Solid& solid = scene.solid;
    const CheckSolids& parts = scene.parts;
    const Labeling& labels = scene.labels;
    const Skeleton sk = baseAndParts(Vec3(-1, -0.05, 0), Vec3(1, -0.05, 0),
                                     {{Vec3(-0.4, 0.37, 0), Vec3(-0.4, 0.39, 0)}, {Vec3(-0.4, 0.13, 0), Vec3(-0.4, 0.2, 0)}});
    RigidTransform across;
    across.translation = Vec3(1.0, 0, 0);
    const KinematicTree tree = buildKinematics(sk, {0, 2, 4}, {RigidTransform{}, RigidTransform{}, across});
    ASSERT_EQ(tree.groups.size(), 3u);
    const auto checker = makeCheckChecker(parts.solids);
    EXPECT_TRUE(collidingPairs(*checker, tree.pose(0)).empty());
    EXPECT_TRUE(collidingPairs(*checker, tree.pose(~0ull)).empty());

    // The independent test: the voxel probes, peeled by a layer (an upturned box's faces
    // confuse the mesh checker's ray parity).
    const auto probes = makeVoxelChecker(parts.solids, 1);
    const std::vector<RigidTransform> end = tree.pose(~0ull);
    AnimateOptions o = detachOptions(solid, parts);
    for (uint64_t seed = 1; seed <= 3; ++seed) {
        SCOPED_TRACE(seed);
        o.planner.seed = seed;
        o.detach = true;
        const Animation a = animate(tree, *checker, solid, labels, o);
        size_t lidOff = 0, cubeDetached = 0;
        for (const auto& g : a.groups) {
            EXPECT_EQ(g.status, PlanStatus::Solved) << g.name;
            lidOff += g.part == 1 && g.parked && g.detached;
            cubeDetached += g.part == 2 && g.detached;
        }
        EXPECT_EQ(lidOff, 1u);
        EXPECT_EQ(cubeDetached, 0u);  // the cube moves on its joint once the lid is off
        EXPECT_EQ(a.check.collisions, 0u);
        for (size_t p = 0; p < end.size(); ++p)
            EXPECT_LT(glm::length(a.poses.back()[p].translation - end[p].translation), 1e-9) << p;
        expectFreeBy(a, tree, *probes);

        o.detach = false;
        const Animation b = animate(tree, *checker, solid, labels, o);
        EXPECT_GT(b.check.collisions, 0u);
    }
}
