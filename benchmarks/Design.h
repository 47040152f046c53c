// A segmented car-robot for the planning benchmarks: the scene at a resolution, annealed with
// seed 1, its part meshes (kerf 1) and its kinematic tree. Built once per resolution.
#pragma once

#include "transformable/Animate.h"
#include "transformable/ExtractParts.h"
#include "transformable/Kinematics.h"
#include "transformable/Objective.h"
#include "transformable/Segment.h"

#include "Scenes.h"

#include <map>
#include <memory>
#include <string>

namespace bench {

struct Design {
    transformable::PreparedScene ps;
    transformable::SegmentResult seg;
    transformable::PartExtraction parts;
    transformable::KinematicTree tree;
    transformable::AnimateOptions animate;  // the options `run` would use, with one attempt
};

inline const Design& carRobot(int resolution) {
    using namespace transformable;
    static std::map<int, std::unique_ptr<Design>> cache;
    auto& d = cache[resolution];
    if (d) return *d;
    d = std::make_unique<Design>();
    d->ps = loadScene("car-robot", resolution);
    const Scene& scene = d->ps.scene;
    SegmentOptions so;
    so.objective.weights = scene.weights;
    so.seed = 1;
    d->seg = segment(d->ps.segmentInput(), so);
    Objective sites(d->ps.source.solid, nullptr, d->ps.prepared.target, d->ps.prepared.plane, d->ps.prepared.ds, so.objective);
    const std::vector<Site> st = sites.sites(d->seg.skeleton);
    d->parts = extractParts(d->ps.source.solid, d->seg.labeling, &st);
    d->tree = buildKinematics(d->seg.skeleton, d->seg.bones, d->seg.transforms);
    d->animate = animateOptionsFor(d->ps, 1);
    d->animate.attempts = 1;  // one whole plan: the benchmarks compare planners on the same problems
    return *d;
}

}  // namespace bench
