// runDesign (Pipeline.h): the pipeline after prepareScene, as `run` and the benchmarks call it.
// The car-robot at resolution 40 with 400 iterations keeps each design to a few seconds.
#include "Planners.h"
#include "transformable/CheckAnimation.h"
#include "transformable/Disassemble.h"
#include "transformable/Error.h"
#include "transformable/Mesh.h"
#include "transformable/Pipeline.h"
#include "transformable/io/SceneIO.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <functional>
#include <memory>
#include <set>
#include <string>

using namespace transformable;

namespace {

// Unlocking off unless asked: the restarts and redesigns are tested as they come.
PreparedScene carAt40(int redesigns, int unlockTries = 0, double targetScale = 1.0, uint64_t variant = 0) {
    Scene sc = io::readScene(std::string(TRANSFORMABLE_SOURCE_DIR) + "/scenes/car-robot/scene.json");
    sc.resolution = 40;
    sc.annealing.maxIterations = 400;
    sc.planning.redesigns = redesigns;
    sc.unlockTries = unlockTries;
    sc.target.scale = targetScale;
    sc.placementVariant = variant;
    // The planners these tests stand in make designs fail to animate on purpose; a part that
    // comes off its joint would rescue them (detaching is tested in test_plan).
    sc.planning.detach = false;
    PrepareSceneOptions po;
    po.fidelity = false;
    return prepareScene(sc, po);
}

// A design is made again only when its own transformed pose is free by the check's test,
// which the car's at the paper's size is not at 40 (its shells cross). At 1.6 times the
// figure, placement variant 2, it is (measured).
constexpr uint64_t kFreeVariant = 2;
PreparedScene freeCarAt40(int redesigns, int unlockTries = 0) { return carAt40(redesigns, unlockTries, 1.6, kFreeVariant); }

// The design alone (no planning) of one seed and placement variant.
RunResult designOf(const PreparedScene& ps, uint64_t seed, uint64_t variant = 0) {
    PreparedScene one = ps;
    one.scene.annealing.seed = seed;
    one.scene.placementVariant = variant;
    RunOptions o;
    o.plan = false;
    return runDesign(one, o);
}

}  // namespace

TEST(Pipeline, RedesignSeedsAreDistinctAndExactInJson) {
    std::set<uint64_t> seen;
    for (uint64_t seed : {0ull, 1ull, 2ull, 7ull, (1ull << 53) - 1})
        for (int k = 1; k <= 20; ++k) {
            const uint64_t s = redesignSeed(seed, k);
            EXPECT_LT(s, 1ull << 53);
            EXPECT_TRUE(seen.insert(s).second) << seed << " " << k;
        }
    EXPECT_EQ(redesignSeed(1, 1), redesignSeed(1, 1));
}

// --restarts: every seed is designed and scored; the best is kept, and it is the design that
// seed makes alone, so the report's seed reproduces it.
TEST(Pipeline, RestartsKeepTheBestScoringDesignOfItsSeed) {
    const PreparedScene ps = carAt40(0);
    RunOptions o;
    o.plan = false;
    o.restarts = 3;
    const RunResult r = runDesign(ps, o);
    ASSERT_EQ(r.status, RunStatus::Done);
    ASSERT_EQ(r.tries.size(), 3u);
    size_t best = 0;
    for (size_t k = 0; k < r.tries.size(); ++k) {
        EXPECT_EQ(r.tries[k].seed, 1u + k);
        EXPECT_EQ(r.tries[k].variant, k) << "each restart places by the next variant";
        EXPECT_FALSE(r.tries[k].redesign);
        EXPECT_FALSE(r.tries[k].planned);
        if (r.tries[k].score > r.tries[best].score) best = k;
    }
    for (size_t k = 0; k < r.tries.size(); ++k) EXPECT_EQ(r.tries[k].kept, k == best);
    EXPECT_EQ(r.seed, r.tries[best].seed);
    EXPECT_DOUBLE_EQ(designScore(r.quality, true), r.tries[best].score);
    EXPECT_EQ(r.placementVariant, r.tries[best].variant);
    const RunResult alone = designOf(ps, r.seed, r.placementVariant);
    EXPECT_EQ(alone.refined.labeling.dense, r.refined.labeling.dense);
    // The variants are different designs (the seeds alone would not be: the placement
    // ignores the annealer's result).
    EXPECT_NE(designOf(ps, 1, 0).refined.labeling.dense, designOf(ps, 1, 1).refined.labeling.dense);
    EXPECT_EQ(designOf(ps, 1, 0).refined.labeling.dense, designOf(ps, 2, 0).refined.labeling.dense);
    EXPECT_EQ(alone.parts.meshes.size(), r.parts.meshes.size());
    EXPECT_TRUE(r.animation.poses.empty()) << "no planning without plan";
}

// While no planning attempt is collision-free, the design is made again from redesignSeed;
// the first free design is kept, else the one with the fewest colliding samples.
TEST(Pipeline, DesignsThatCannotBeAnimatedAreMadeAgain) {
    // Every design detours: all three are planned and collide; the fewest is kept.
    {
        const PreparedScene ps = freeCarAt40(2);
        RunOptions o;
        o.planJointWith = testutil::halfTurnDetour;
        const RunResult r = runDesign(ps, o);
        ASSERT_EQ(r.status, RunStatus::Done);
        ASSERT_EQ(r.tries.size(), 3u);
        size_t fewest = 0;
        for (size_t k = 0; k < 3; ++k) {
            EXPECT_TRUE(r.tries[k].planned);
            EXPECT_GT(r.tries[k].collidingSamples, 0u);
            EXPECT_EQ(r.tries[k].redesign, k > 0);
            if (r.tries[k].collidingSamples < r.tries[fewest].collidingSamples) fewest = k;
        }
        EXPECT_EQ(r.tries[0].seed, 1u);
        EXPECT_EQ(r.tries[1].seed, redesignSeed(1, 1));
        EXPECT_EQ(r.tries[2].seed, redesignSeed(1, 2));
        // Redesign k places by the first design's variant + k / 2: the same twice, then the next.
        for (size_t k = 0; k < 3; ++k) EXPECT_EQ(r.tries[k].variant, kFreeVariant + k / 2);
        EXPECT_TRUE(r.tries[fewest].kept);
        EXPECT_EQ(r.seed, r.tries[fewest].seed);
        EXPECT_FALSE(r.collisionFree());
        EXPECT_EQ(r.animation.check.collisions, r.tries[fewest].collidingSamples);
        // The kept design's labels are those its seed makes alone.
        EXPECT_EQ(designOf(ps, r.seed, r.placementVariant).refined.labeling.dense, r.refined.labeling.dense);
        EXPECT_EQ(r.endPose.overlappingPairs, measurePoseOverlap(r.checkParts.solids, r.animation.poses.back()).overlappingPairs);
    }
    // No redesigns: the one design, as it came.
    {
        const PreparedScene ps = carAt40(0);
        RunOptions o;
        o.planJointWith = testutil::halfTurnDetour;
        const RunResult r = runDesign(ps, o);
        ASSERT_EQ(r.tries.size(), 1u);
        EXPECT_TRUE(r.tries[0].kept);
        EXPECT_FALSE(r.collisionFree());
    }
    // The paper's one-level design overlaps in its own transformed pose: no new design is
    // made for it, whatever its animation.
    {
        PreparedScene ps = carAt40(2);
        ps.scene.weightProfile = WeightProfile::Paper;
        ps.scene.refine = RefinePreset::None;
        const RunResult r = runDesign(ps);
        ASSERT_GT(r.endPose.maxPenetrationVoxels, 1.0) << "the one-level car overlaps (docs/results.md)";
        EXPECT_FALSE(r.collisionFree());
        EXPECT_EQ(r.tries.size(), 1u);
    }
    // A placed design whose own transformed pose collides is made again, by the next
    // placement variant (a new seed alone does not change a placed design); the one-level
    // rule above would keep it.
    {
        // Unconfined, the car's parts at 40 cross (docs/results.md, "Confined"); variant 2 the
        // most since the regions are measured by thickness (1.2 % of the part volume by labels).
        PreparedScene ps = carAt40(1, 0, 1.0, 2);
        ps.scene.confineCost = -1.0;
        ps.scene.clearKept = false;    // ... where clearing would leave the crossing voxels out
        RunOptions o;
        o.planJointWith = testutil::halfTurnDetour;
        const RunResult r = runDesign(ps, o);
        ASSERT_EQ(r.tries.size(), 2u);
        EXPECT_TRUE(r.tries[1].planned);
        EXPECT_EQ(r.tries[1].variant, 3u) << "redesign 1 plans the same placement only after a free transformed pose";
        if (r.tries[0].kept) {
            EXPECT_FALSE(r.endPose.collisionFree()) << "the first placement crosses";
        }
    }
    // Only the first design detours (the log says when a design's planning starts): the
    // redesigns plan with our planner, and stop at the first collision-free design.
    {
        const PreparedScene ps = freeCarAt40(2);
        int planned = 0;
        RunOptions o;
        o.log = [&planned](const std::string& line) {
            if (line.rfind("plan: ", 0) == 0 && line.find("joint groups") != std::string::npos) ++planned;
        };
        o.planJointWith = [&planned](const JointProblem& p, const PlannerOptions& po) {
            return planned == 1 ? testutil::halfTurnDetour(p, po) : planJoint(p, po);
        };
        const RunResult r = runDesign(ps, o);
        ASSERT_GE(planned, 2);
        ASSERT_EQ(r.tries.size(), size_t(planned));
        EXPECT_GT(r.tries[0].collidingSamples, 0u);
        for (int k = 0; k + 1 < planned; ++k) EXPECT_GT(r.tries[size_t(k)].collidingSamples, 0u) << "planned on after a free design";
        if (planned < 3) {
            EXPECT_EQ(r.tries.back().collidingSamples, 0u);
            EXPECT_TRUE(r.tries.back().kept);
            EXPECT_TRUE(r.collisionFree());
        }
        EXPECT_EQ(r.tries[1].seed, redesignSeed(1, 1));
    }
}

// With unlocking, --restarts keeps the best-scoring design among those with no locked group:
// here the better-scoring of two placements is declared locked, and the other is kept.
TEST(Pipeline, RestartsPreferADesignThatCanBePutTogether) {
    const PreparedScene ps = carAt40(0, 8);
    const double s0 = designOf(ps, 1, 0).tries[0].score, s1 = designOf(ps, 2, 1).tries[0].score;
    ASSERT_NE(s0, s1);
    const uint64_t better = s1 > s0 ? 1 : 0;
    RunOptions o;
    o.plan = false;
    o.restarts = 2;
    o.lockedGroupsWith = [better](uint64_t v) { return v == better ? std::vector<std::string>{"chest"} : std::vector<std::string>{}; };
    const RunResult r = runDesign(ps, o);
    ASSERT_EQ(r.tries.size(), 2u);
    EXPECT_EQ(r.placementVariant, 1 - better);
    EXPECT_TRUE(r.quality.lockedGroups.empty());
    // Both locked: the better-scoring, as without unlocking.
    o.lockedGroupsWith = [](uint64_t) { return std::vector<std::string>{"chest"}; };
    EXPECT_EQ(runDesign(ps, o).placementVariant, better);
}

// unlock_tries: a redesign whose design has a locked joint group is not planned; the next
// placement variant is designed in its place. Every plan detours here, so every redesign is
// made; variants 1 to 3 are taken as locked.
TEST(Pipeline, RedesignsSkipLockedDesignsForTheNextVariant) {
    const uint64_t b = kFreeVariant;  // the first design's variant
    auto locked = [b](uint64_t v) { return v >= b + 1 && v <= b + 3; };
    RunOptions o;
    o.planJointWith = testutil::halfTurnDetour;
    o.lockedGroupsWith = [&](uint64_t v) { return locked(v) ? std::vector<std::string>{"chest"} : std::vector<std::string>{}; };
    const RunResult r = runDesign(freeCarAt40(2, 8), o);
    ASSERT_EQ(r.status, RunStatus::Done);
    // The first design (variant b) planned; redesign 1 plans it again from a new seed; redesign
    // 2 tries variant b + 1, locked like b + 2 and b + 3, and plans variant b + 4.
    std::vector<uint64_t> variants;
    std::vector<bool> planned;
    for (const DesignTry& t : r.tries) {
        variants.push_back(t.variant);
        planned.push_back(t.planned);
        EXPECT_EQ(t.lockedGroups.empty(), !locked(t.variant));
    }
    EXPECT_EQ(variants, (std::vector<uint64_t>{b, b, b + 1, b + 2, b + 3, b + 4}));
    EXPECT_EQ(planned, (std::vector<bool>{true, true, false, false, false, true}));
    EXPECT_EQ(r.tries[5].seed, redesignSeed(1, 2));
    // A budget of one skip: variant b + 1 is skipped, b + 2 is locked too and not planned.
    const RunResult one = runDesign(freeCarAt40(2, 1), o);
    std::vector<uint64_t> v1;
    for (const DesignTry& t : one.tries) v1.push_back(t.variant);
    EXPECT_EQ(v1, (std::vector<uint64_t>{b, b, b + 1, b + 2}));
    EXPECT_FALSE(one.tries.back().planned);
    // A locked first design: planned with one attempt (the scene's are 4), and the odd redesign
    // does not plan it again, it moves on.
    o.lockedGroupsWith = [b](uint64_t v) { return v == b ? std::vector<std::string>{"chest"} : std::vector<std::string>{}; };
    std::vector<std::string> lines;
    o.log = [&lines](const std::string& line) {
        if (line.rfind("plan: ", 0) == 0) lines.push_back(line);
    };
    const RunResult first = runDesign(freeCarAt40(2, 8), o);
    std::vector<uint64_t> vf;
    for (const DesignTry& t : first.tries) vf.push_back(t.variant);
    EXPECT_EQ(vf, (std::vector<uint64_t>{b, b + 1, b + 2}));
    EXPECT_TRUE(first.tries[0].planned) << "the first design is planned, locked or not";
    ASSERT_GE(lines.size(), 3u);
    EXPECT_EQ(lines[0], "plan: the design is locked, one attempt before redesigning");
    EXPECT_NE(lines[1].find("joint groups"), std::string::npos);
    // Its moves, one attempt checked, and no further attempt before the next design's groups.
    std::vector<std::string> attempts;
    size_t next = 2;
    for (; next < lines.size() && lines[next].find("joint groups") == std::string::npos; ++next)
        if (lines[next].rfind("plan: attempt ", 0) == 0) attempts.push_back(lines[next]);
    EXPECT_LT(next, lines.size()) << "the next design is planned";
    ASSERT_EQ(attempts.size(), 1u) << "no further attempts of the first design";
    EXPECT_EQ(attempts[0].rfind("plan: attempt 1 of 1: ", 0), 0u) << attempts[0];
    o.log = nullptr;
    // With unlocking off the schedule is the old one: variants b, b, b + 1, each planned.
    const RunResult plain = runDesign(freeCarAt40(2, 0), o);
    ASSERT_EQ(plain.tries.size(), 3u);
    for (size_t k = 0; k < 3; ++k) {
        EXPECT_EQ(plain.tries[k].variant, b + k / 2);
        EXPECT_TRUE(plain.tries[k].planned);
    }
}

// The locked groups a run reports come from the design's labels; the planner probes the
// voxelized part meshes instead, cut a kerf apart. What the meshes lock, the labels lock too
// (measured: on one variant of four the labels lock one group more), in the transformed pose
// and, part by part, in the source pose.
TEST(Pipeline, TheLockedGroupsOfTheLabelsAreThoseOfThePartMeshes) {
    const PreparedScene ps = carAt40(0, 0, 1.0);
    size_t lockedAtRest = 0, lockedGroups = 0;  // over the variants
    for (uint64_t v = 0; v < 4; ++v) {
        const RunResult r = designOf(ps, 1, v);
        const KinematicTree tree = buildKinematics(r.segmentation.skeleton, r.segmentation.bones, r.refined.transforms);
        const CheckSolids solids = voxelizeParts(r.parts.meshes, ps.source.solid.lattice, r.refined.leftOut > 0, r.names);
        std::vector<Box3> boxes;
        for (const Solid& s : solids.solids) boxes.push_back(s.bounds);
        DisassembleOptions o;
        o.step = ps.source.solid.lattice.h;
        const auto meshes = makeCheckChecker(solids.solids);
        const DisassembleResult d = disassembleGroups(tree, *meshes, boxes, animateOptionsFor(ps, 1).sagittalNormal, o);
        std::vector<std::string> names;
        for (int u : d.stuck) names.push_back(tree.groups[size_t(u)].name);
        for (const std::string& g : names)
            EXPECT_NE(std::find(r.quality.lockedGroups.begin(), r.quality.lockedGroups.end(), g),
                      r.quality.lockedGroups.end())
                << "variant " << v << ": " << g << " is locked by the meshes, not by the labels";
        EXPECT_LE(r.quality.lockedGroups.size(), names.size() + 1) << "variant " << v;
        // The same of the parts locked in the source pose.
        const DisassembleResult rest = disassembleParts(tree, *meshes, boxes, o);
        for (int u : rest.stuck)
            EXPECT_NE(std::find(r.quality.lockedAtRest.begin(), r.quality.lockedAtRest.end(), r.names[size_t(u)]),
                      r.quality.lockedAtRest.end())
                << "variant " << v << ": " << r.names[size_t(u)] << " is locked at rest by the meshes, not by the labels";
        EXPECT_LE(r.quality.lockedAtRest.size(), rest.stuck.size() + 1) << "variant " << v;
        EXPECT_EQ(rest.order.size() + rest.stuck.size() + 1, tree.parts.size()) << "every part but the base out or stuck";
        lockedAtRest += rest.stuck.size();
        lockedGroups += d.stuck.size();
        EXPECT_EQ(d.order.size() + d.stuck.size() + 1, tree.groups.size()) << "every group but the base's out or stuck";
        EXPECT_EQ(d.blockers.size(), tree.groups.size());
        EXPECT_TRUE(d.turns);
    }
    // Since the regions are measured by thickness, no part of the car at 40 is locked at rest
    // at any size (measured: 1 to 1.6, variants 0 to 3), and at the paper's size variant 2
    // has two groups locked by its labels (the chest and the elbows).
    EXPECT_GT(lockedGroups + lockedAtRest, 0u) << "the meshes lock something, so the comparison is not empty";
}

// Confinement (the default, confine 20) makes designs that can be put together: at 64, the
// toy's (sized 1.6) and the car's (the paper's size) first two placement variants have a
// transformed pose that is free by the check's test on their part meshes, no joint group
// locked and no part locked at rest. Since the regions are measured by thickness, the toy at
// the paper's size has its arms locked at 64 (measured: variants 0 and 1; free at 1.1 and
// 1.6). Unconfined, the car's variant 0 keeps parts through each other and locked groups.
// (Regions by half the target's depth, the default; see region_thickness below.)
TEST(Pipeline, ConfinedDesignsCanBeTakenApart) {
    for (const char* name : {"cylinder-toy", "car-robot"}) {
        Scene sc = io::readScene(std::string(TRANSFORMABLE_SOURCE_DIR) + "/scenes/" + name + "/scene.json");
        sc.resolution = 64;
        sc.target.scale = std::string(name) == "cylinder-toy" ? 1.6 : 1.0;
        sc.target.scaleFit = false;
        // Half the depth, the default, where this was measured: the toy's scene takes the
        // whole depth, and at 64 its designs at 1.5 and 1.6 then have locked groups.
        sc.regionThickness = 0.5;
        sc.annealing.maxIterations = 400;
        ASSERT_EQ(sc.confineCost, 20.0) << "the default";
        PrepareSceneOptions po;
        po.fidelity = false;
        PreparedScene ps = prepareScene(sc, po);
        auto endPose = [&](const RunResult& r) {
            const KinematicTree tree = buildKinematics(r.segmentation.skeleton, r.segmentation.bones, r.refined.transforms);
            const CheckSolids cs = voxelizeParts(r.parts.meshes, ps.source.solid.lattice, r.refined.leftOut > 0, r.names);
            return measurePoseOverlap(cs.solids, tree.pose((1ull << tree.groups.size()) - 1));
        };
        for (uint64_t v = 0; v < 2; ++v) {
            SCOPED_TRACE(std::string(name) + ", variant " + std::to_string(v));
            const RunResult r = designOf(ps, 1, v);
            EXPECT_EQ(endPose(r).inseparablePairs, 0u);
            EXPECT_TRUE(r.quality.lockedGroups.empty()) << r.quality.lockedGroups.size() << " groups locked";
            EXPECT_TRUE(r.quality.lockedAtRest.empty()) << r.quality.lockedAtRest.size() << " parts locked at rest";
            EXPECT_EQ(r.quality.maxComponents, 1);
            EXPECT_EQ(r.quality.sourceSurfaceKept, 1.0);
        }
        if (std::string(name) == "car-robot") {
            ps.scene.confineCost = -1.0;
            ps.scene.clearKept = false;  // the crossing shells kept, as the settling leaves them
            const RunResult r = designOf(ps, 1, 0);
            EXPECT_GT(endPose(r).inseparablePairs, 0u) << "unconfined";
            EXPECT_FALSE(r.quality.lockedGroups.empty()) << "unconfined";
            // Cleared, the same design's crossing surface voxels are left out, and no pair is
            // inseparable any more (measured; docs/design.md decision 16).
            ps.scene.clearKept = true;
            const RunResult cleared = designOf(ps, 1, 0);
            EXPECT_GT(cleared.refined.cleared, 0u);
            EXPECT_EQ(endPose(cleared).inseparablePairs, 0u) << "unconfined, cleared";
            EXPECT_GE(cleared.quality.sourceSurfaceKept, 0.98);  // measured 0.988: unconfined, much crosses
        }
    }
}

// A figure larger than the source can fill: at target.scale 1.5 the chair's seat and back
// claim all of the board, and a leg's placement claimed nothing, so the leg had no voxel and
// its mesh no triangle (run stopped: "leg_front.L: mesh has no triangles"). Every part keeps
// at least one voxel and a closed mesh that the check can voxelize.
TEST(Pipeline, EveryPartKeepsVoxelsWhenTheFigureOutgrowsTheSource) {
    Scene sc = io::readScene(std::string(TRANSFORMABLE_SOURCE_DIR) + "/scenes/board-chair/scene.json");
    sc.resolution = 64;
    sc.annealing.maxIterations = 400;
    sc.target.scale = 1.5;
    PrepareSceneOptions po;
    po.fidelity = false;
    const PreparedScene ps = prepareScene(sc, po);
    const RunResult r = designOf(ps, 1, 0);
    ASSERT_EQ(r.parts.meshes.size(), r.names.size());
    for (size_t p = 0; p < r.names.size(); ++p) {
        SCOPED_TRACE(r.names[p]);
        EXPECT_GT(r.refined.labeling.weight[p], 0u);
        EXPECT_GT(signedVolume(r.parts.meshes[p]), 0.0);
    }
    EXPECT_EQ(r.quality.maxComponents, 1);
    EXPECT_NO_THROW(voxelizeParts(r.parts.meshes, ps.source.solid.lattice, r.refined.leftOut > 0, r.names));
}

TEST(Pipeline, WithoutPartsTheDesignIsTheSameAndHasNoMeshes) {
    const PreparedScene ps = carAt40(0);
    RunOptions o;
    o.plan = false;
    const RunResult with = runDesign(ps, o);
    o.parts = false;
    const RunResult without = runDesign(ps, o);
    EXPECT_EQ(without.names, with.names);
    EXPECT_FALSE(with.parts.meshes.empty());
    EXPECT_TRUE(without.parts.meshes.empty());
    EXPECT_EQ(without.refined.labeling.label, with.refined.labeling.label);
    EXPECT_EQ(without.segmentation.terms.total(), with.segmentation.terms.total());
    EXPECT_EQ(without.quality.silhouette.front, with.quality.silhouette.front);
}

// target.scale "fit": each size is designed as it would be alone, scored by sizeScore, and
// the best-scoring size chosen; a scene without a target model has nothing to fit.
TEST(Pipeline, TargetScaleSearchChoosesTheBestScoringSize) {
    Scene sc = io::readScene(std::string(TRANSFORMABLE_SOURCE_DIR) + "/scenes/car-robot/scene.json");
    sc.resolution = 40;
    sc.annealing.maxIterations = 100;
    PrepareSceneOptions po;
    po.fidelity = false;
    const std::vector<double> scales = {1.0, 1.3};
    const ScaleSearch s = searchTargetScale(sc, RunOptions{}, po, scales);
    ASSERT_FALSE(s.cancelled);
    ASSERT_EQ(s.scales, scales);
    ASSERT_EQ(s.scores.size(), 2u);
    EXPECT_EQ(s.chosen, s.scores[1] > s.scores[0] ? 1.3 : 1.0);
    for (size_t i = 0; i < scales.size(); ++i) {
        Scene sized = sc;
        sized.target.scale = scales[i];
        const RunResult alone = designOf(prepareScene(sized, po), sc.annealing.seed);
        EXPECT_DOUBLE_EQ(sizeScore(alone.quality), s.scores[i]) << scales[i];
    }
    EXPECT_NE(s.scores[0], s.scores[1]) << "the size changes the design";
    // A time limit bounds the whole search: spent by the first size, the second is skipped.
    RunOptions quick;
    quick.timeLimitSeconds = 1e-3;
    const ScaleSearch limited = searchTargetScale(sc, quick, po, scales);
    EXPECT_EQ(limited.scales, std::vector<double>{1.0});
    EXPECT_EQ(limited.chosen, 1.0);
    Scene noModel = io::readScene(std::string(TRANSFORMABLE_SOURCE_DIR) + "/scenes/car-robot/scene.json");
    noModel.target.model.clear();
    EXPECT_THROW(searchTargetScale(noModel, RunOptions{}, po, scales), InputError);
}

// With unlocking, the search looks for a size whose design can be put together: down the
// sizes by score, a locked one goes on to its next placement variants first, a free one is
// taken at once, and when none can be put together the best-scoring size stays chosen. The
// locks are given by the lockedGroupsWith hook (the designs themselves are real).
TEST(Pipeline, TargetScaleSearchLooksPastLockedDesigns) {
    Scene sc = io::readScene(std::string(TRANSFORMABLE_SOURCE_DIR) + "/scenes/car-robot/scene.json");
    sc.resolution = 40;
    sc.annealing.maxIterations = 100;
    ASSERT_EQ(sc.refine, RefinePreset::Place);
    ASSERT_GT(sc.unlockTries, 2);
    PrepareSceneOptions po;
    po.fidelity = false;
    const std::vector<double> scales = {1.0, 1.3, 1.5};
    RunOptions noLocks;
    noLocks.lockedGroupsWith = [](uint64_t) { return std::vector<std::string>{}; };
    const ScaleSearch plain = searchTargetScale(sc, noLocks, po, scales);
    ASSERT_EQ(plain.scores.size(), 3u);
    EXPECT_EQ(plain.assemblable, std::vector<char>(3, 1));
    EXPECT_TRUE(plain.chosenAssemblable);
    EXPECT_EQ(plain.variant, 0u);
    const size_t best = size_t(std::find(scales.begin(), scales.end(), plain.chosen) - scales.begin());
    std::vector<size_t> order = {0, 1, 2};
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return plain.scores[a] > plain.scores[b]; });
    ASSERT_EQ(order[0], best);
    // The hook sees the designs in the order made: first one per size, then the search's.
    auto search = [&](std::function<bool(size_t call, uint64_t variant)> locked) {
        RunOptions o;
        auto calls = std::make_shared<size_t>(0);
        o.lockedGroupsWith = [calls, locked](uint64_t v) {
            const bool l = locked((*calls)++, v);
            return l ? std::vector<std::string>{"chest"} : std::vector<std::string>{};
        };
        return searchTargetScale(sc, o, po, scales);
    };
    // The best size locked at first, and its variant 0 again; variant 1 can be put together.
    const ScaleSearch next = search([&](size_t call, uint64_t v) { return call < 3 ? call == best : v == 0; });
    EXPECT_EQ(next.scores, plain.scores);
    EXPECT_EQ(next.assemblable[best], 0);
    EXPECT_EQ(next.chosen, plain.chosen);
    EXPECT_EQ(next.variant, 1u);
    EXPECT_TRUE(next.chosenAssemblable);
    // Every variant of the best size locked: the next size by score, free, is taken.
    const ScaleSearch second = search([&](size_t call, uint64_t) { return call < 3 ? call == best : true; });
    EXPECT_EQ(second.chosen, scales[order[1]]);
    EXPECT_EQ(second.variant, 0u);
    EXPECT_TRUE(second.chosenAssemblable);
    // Nothing can be put together: the best-scoring size, as without unlocking.
    const ScaleSearch none = search([](size_t, uint64_t) { return true; });
    EXPECT_EQ(none.chosen, plain.chosen);
    EXPECT_EQ(none.variant, 0u);
    EXPECT_FALSE(none.chosenAssemblable);
    Scene off = sc;
    off.unlockTries = 0;
    RunOptions lockedAll;
    lockedAll.lockedGroupsWith = [](uint64_t) { return std::vector<std::string>{"chest"}; };
    const ScaleSearch without = searchTargetScale(off, lockedAll, po, scales);
    EXPECT_EQ(without.chosen, plain.chosen);
    EXPECT_EQ(without.variant, 0u);
}
