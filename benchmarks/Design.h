// The car-robot planning problems of the benchmarks, built once per resolution by the
// library's pipeline (runDesign, Pipeline.h) with seed 1, the design alone (no planning):
//   carRobot: the paper's one-level design (weights paper, refine none): Voronoi parts with
//             their bisector cuts (kerf 1) and the tree of the bone-to-bone transforms;
//   placedCarRobot: the design `run` makes with the defaults (the second level, refine
//             place), its part meshes from the labels, the tree of its placed transforms, and
//             the check's voxel test on the meshes voxelized again, the checker `run` plans with.
#pragma once

#include "transformable/Animate.h"
#include "transformable/CheckAnimation.h"
#include "transformable/Kinematics.h"
#include "transformable/Pipeline.h"

#include "Scenes.h"

#include <map>
#include <memory>
#include <utility>

namespace bench {

struct PlanningProblem {
    transformable::PreparedScene ps;
    transformable::RunResult design;    // segmentation, refined labels, part meshes
    transformable::KinematicTree tree;  // of design.refined.transforms
    std::unique_ptr<transformable::CollisionChecker> checker;  // placedCarRobot only: the check's voxel test
    transformable::AnimateOptions animate;  // the options `run` would use, with one attempt
    const transformable::Solid& kept() const { return design.refined.kept; }
    const transformable::Labeling& labeling() const { return design.refined.labeling; }
};

// Built once per resolution and kind.
inline const PlanningProblem& carRobotProblem(int resolution, bool placed) {
    using namespace transformable;
    static std::map<std::pair<int, bool>, std::unique_ptr<PlanningProblem>> cache;
    auto& d = cache[{resolution, placed}];
    if (d) return *d;
    d = std::make_unique<PlanningProblem>();
    Scene scene = io::readScene(std::string(TRANSFORMABLE_SOURCE_DIR) + "/scenes/car-robot/scene.json");
    scene.resolution = resolution;
    scene.annealing.seed = 1;
    if (!placed) {
        scene.weightProfile = WeightProfile::Paper;
        scene.refine = RefinePreset::None;
    }
    PrepareSceneOptions po;
    po.fidelity = false;  // measured by bench_volume BM_Fidelity, not in every setup
    d->ps = prepareScene(scene, po);
    RunOptions ro;
    ro.plan = false;
    d->design = runDesign(d->ps, ro);
    const RunResult& r = d->design;
    d->tree = buildKinematics(r.segmentation.skeleton, r.segmentation.bones, r.refined.transforms);
    if (placed)
        d->checker = makeCheckChecker(voxelizeParts(r.parts.meshes, d->ps.source.solid.lattice, r.refined.leftOut > 0, r.names).solids);
    d->animate = animateOptionsFor(d->ps, 1);
    d->animate.attempts = 1;  // one whole plan: the benchmarks compare planners on the same problems
    return *d;
}

inline const PlanningProblem& carRobot(int resolution) { return carRobotProblem(resolution, false); }
inline const PlanningProblem& placedCarRobot(int resolution) { return carRobotProblem(resolution, true); }

}  // namespace bench
