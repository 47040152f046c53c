#include "transformable/Pipeline.h"

#include <chrono>

namespace transformable {

PrepareOptions prepareOptionsFor(const Scene& scene) {
    PrepareOptions o;
    o.rotateDeg = scene.target.rotateDeg;
    o.planeNormalGiven = scene.planeNormalGiven;
    o.planeNormal = scene.planeNormal;
    o.planePointGiven = scene.planePointGiven;
    o.planePoint = scene.planePoint;
    o.sourceName = scene.source;
    o.targetName = scene.target.model.empty() ? scene.target.skeleton : scene.target.model;
    return o;
}

SegmentInput PreparedScene::segmentInput() const {
    SegmentInput si;
    si.source = &source.solid;
    si.target = hasTarget() ? &target.solid : nullptr;
    si.embedded = prepared.embedded;
    si.target_skeleton = prepared.target;
    si.plane = prepared.plane;
    si.sourceBounds = prepared.sourceBounds;
    si.ds = prepared.ds;
    return si;
}

PreparedScene prepareScene(const Scene& scene) {
    using clock = std::chrono::steady_clock;
    auto since = [](clock::time_point t) { return std::chrono::duration<double>(clock::now() - t).count(); };
    PreparedScene p;
    p.scene = scene;
    auto t = clock::now();
    p.inputs = io::loadSceneInputs(scene);
    p.loadSeconds = since(t);
    t = clock::now();
    p.prepared = prepare(p.inputs.source, p.inputs.target, p.inputs.hasTargetModel ? &p.inputs.targetModel : nullptr,
                         prepareOptionsFor(scene));
    p.prepareSeconds = since(t);
    t = clock::now();
    VoxelizeOptions vo;
    vo.resolution = scene.resolution;
    vo.voxelSize = scene.voxelSize;
    p.source = voxelize(p.inputs.source, vo, scene.source);
    if (p.hasTarget()) p.target = voxelizeLike(p.prepared.targetModel, p.source.solid, scene.target.model);
    p.voxelizeSeconds = since(t);
    return p;
}

}  // namespace transformable
