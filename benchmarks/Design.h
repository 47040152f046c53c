// A segmented car-robot for the planning benchmarks: the scene at a resolution, annealed with
// seed 1, its part meshes (kerf 1) and its kinematic tree. Built once per resolution.
// placedCarRobot: the design `run` makes with the defaults (the second level, refine place),
// its part meshes from the labels, the tree of its placed transforms, and the check's voxel
// test on the meshes voxelized again, the checker `run` plans with.
#pragma once

#include "transformable/Animate.h"
#include "transformable/CheckAnimation.h"
#include "transformable/ExtractParts.h"
#include "transformable/Kinematics.h"
#include "transformable/Objective.h"
#include "transformable/Segment.h"

#include "Scenes.h"

#include <map>
#include <utility>
#include <memory>
#include <string>

namespace bench {

struct Design {
    transformable::PreparedScene ps;
    transformable::SegmentResult seg;
    transformable::RefineResult refined;  // placedCarRobot only
    std::unique_ptr<transformable::CollisionChecker> checker;  // placedCarRobot only: the check's voxel test
    transformable::PartExtraction parts;
    transformable::KinematicTree tree;
    transformable::AnimateOptions animate;  // the options `run` would use, with one attempt
};

// Built once per resolution and kind.
inline const Design& carRobotDesign(int resolution, bool placed) {
    using namespace transformable;
    static std::map<std::pair<int, bool>, std::unique_ptr<Design>> cache;
    auto& d = cache[{resolution, placed}];
    if (d) return *d;
    d = std::make_unique<Design>();
    d->ps = loadScene("car-robot", resolution);
    const Scene& scene = d->ps.scene;
    SegmentOptions so;
    so.objective.weights = placed ? effectiveWeights(scene) : scene.weights;
    so.seed = 1;
    d->seg = segment(d->ps.segmentInput(), so);
    if (placed) {
        d->refined = refineScene(d->ps, d->seg, refineOptionsFor(RefinePreset::Place, scene.hollowVoxels));
        d->parts = extractParts(d->refined.kept, d->refined.labeling, nullptr, ExtractOptions{scene.kerfVoxels, 3});
        d->tree = buildKinematics(d->seg.skeleton, d->seg.bones, d->refined.transforms);
        std::vector<std::string> names;
        for (size_t i = 0; i < d->parts.meshes.size(); ++i) names.push_back("part " + std::to_string(i));
        d->checker = makeCheckChecker(
            voxelizeParts(d->parts.meshes, d->ps.source.solid.lattice, d->refined.leftOut > 0, names).solids);
    } else {
        Objective sites(d->ps.source.solid, nullptr, d->ps.prepared.target, d->ps.prepared.plane, d->ps.prepared.ds,
                        so.objective);
        const std::vector<Site> st = sites.sites(d->seg.skeleton);
        d->parts = extractParts(d->ps.source.solid, d->seg.labeling, &st);
        d->tree = buildKinematics(d->seg.skeleton, d->seg.bones, d->seg.transforms);
    }
    d->animate = animateOptionsFor(d->ps, 1);
    d->animate.attempts = 1;  // one whole plan: the benchmarks compare planners on the same problems
    return *d;
}

inline const Design& carRobot(int resolution) { return carRobotDesign(resolution, false); }
inline const Design& placedCarRobot(int resolution) { return carRobotDesign(resolution, true); }

}  // namespace bench
