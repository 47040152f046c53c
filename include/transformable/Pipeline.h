// Pipeline.h: the first stages wired together for a scene: load its files, preprocess the
// target (Prepare.h), voxelize the source at the scene's resolution and the target model on
// the same lattice. The CLI, the tests and the benchmarks start from here.
#pragma once

#include "transformable/Prepare.h"
#include "transformable/Scene.h"
#include "transformable/Segment.h"
#include "transformable/Voxelize.h"
#include "transformable/io/SceneIO.h"

namespace transformable {

struct PreparedScene {
    Scene scene;
    io::SceneInputs inputs;
    PrepareResult prepared;
    VoxelizeResult source;
    VoxelizeResult target;       // empty without a target model
    double loadSeconds = 0.0, prepareSeconds = 0.0, voxelizeSeconds = 0.0;

    bool hasTarget() const { return inputs.hasTargetModel; }
    // The annealer's input; it points into this object.
    SegmentInput segmentInput() const;
};

// The scene's preprocessing options (rotation, sagittal plane, file names for messages).
PrepareOptions prepareOptionsFor(const Scene& scene);

PreparedScene prepareScene(const Scene& scene);

}  // namespace transformable
