// Pipeline.h: the first stages wired together for a scene: load its files, preprocess the
// target (Prepare.h), voxelize the source at the scene's resolution and the target model on
// the same lattice. The CLI, the tests and the benchmarks start from here.
#pragma once

#include "transformable/Prepare.h"
#include "transformable/Refine.h"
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

// What a run at the scene's resolution will need, estimated before anything is voxelized:
// lattice and occupied voxels of the source and the target model (occupied from the meshes'
// enclosed volumes; the whole lattice for open meshes), and bytes: a fixed base plus a cost
// per lattice voxel and per occupied voxel, measured on this project's runs (the part grids
// and meshes of the export included).
struct MemoryEstimate {
    double latticeVoxels = 0.0;   // source and target lattices
    double occupiedVoxels = 0.0;  // source and target solids
    double bytes = 0.0;           // peak resident memory
    long long resolution = 0;     // the resolution estimated
    double voxelSize = 0.0;       // its voxel size
};
MemoryEstimate estimateMemory(const TriangleMesh& source, const TriangleMesh* target, long long resolution,
                              double voxelSize = 0.0);
// The largest resolution up to `upTo` whose estimate fits `budget` bytes (0 if not even 8 does).
long long fittingResolution(const TriangleMesh& source, const TriangleMesh* target, double budget, long long upTo);
// Half of the machine's physical memory: the default budget of a run.
double defaultMemoryBudget();

struct PrepareSceneOptions {
    double maxMemoryBytes = 0.0;  // refuse (InputError) when the estimate exceeds this; 0: defaultMemoryBudget()
};

// The second level (Refine.h) of a segmentation of this scene: the target model (or the
// target skeleton's capsules), the parts' transforms, their bone centres in S as sites.
RefineResult refineScene(const PreparedScene& scene, const SegmentResult& segmentation, const RefineOptions& options);

// The scene's preprocessing options (rotation, sagittal plane, file names for messages).
PrepareOptions prepareOptionsFor(const Scene& scene);

// Throws InputError naming the scene file when the memory estimate exceeds the budget, with
// the estimate and a resolution that would fit, before voxelizing.
PreparedScene prepareScene(const Scene& scene, const PrepareSceneOptions& options = {});

}  // namespace transformable
