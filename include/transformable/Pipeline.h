// Pipeline.h: the first stages wired together for a scene: load its files, preprocess the
// target (Prepare.h), voxelize the source at the scene's resolution and the target model on
// the same lattice. The CLI, the tests and the benchmarks start from here.
#pragma once

#include "transformable/Animate.h"
#include "transformable/Fidelity.h"
#include "transformable/Prepare.h"
#include "transformable/Refine.h"
#include "transformable/Scene.h"
#include "transformable/Segment.h"
#include "transformable/Voxelize.h"
#include "transformable/io/SceneIO.h"

#include <string>
#include <vector>

namespace transformable {

// One probe of a resolution search: the area each mesh's grid loses on thin features.
struct ResolutionProbe {
    long long resolution = 0;
    double sourceThinLost = 0.0;  // FidelityResult::thinLostFraction of the source
    double targetThinLost = 0.0;  // of the target model (0 without one)
    bool keeps = false;           // both at most the threshold
};

struct ResolutionSearchOptions {
    long long from = 64;                     // the smallest resolution probed
    long long upTo = 512;                    // the largest probed (and within the memory budget)
    long long failsAt = 0;                   // a resolution already known to lose too much (0: none)
    double threshold = kThinLostThreshold;   // most thin area a grid may lose, per mesh
    double budget = 0.0;                     // memory budget in bytes (0: defaultMemoryBudget())
    FidelityOptions fidelity;                // how each probe measures
};

struct ResolutionSearch {
    long long resolution = 0;     // the smallest probed resolution that keeps both meshes (0: none did)
    long long largestFitting = 0; // the largest resolution within upTo and the memory budget
    double bytes = 0.0;           // memory estimate at `resolution`
    std::vector<ResolutionProbe> probes;  // in the order probed
    bool ran() const { return !probes.empty(); }
};

// The smallest resolution in [from, largestFitting] whose grid keeps the source and the
// target model (each loses at most `threshold` of its area on thin features), measured by
// voxelizing and measureFidelity: the resolution grows by half until one keeps, then the
// interval is bisected down to 8 voxels. Loss is not always monotone in the resolution, so
// this is the smallest of those probed; every probe is kept for the report.
ResolutionSearch keepingResolution(const TriangleMesh& source, const TriangleMesh* target,
                                   const ResolutionSearchOptions& options = {});

struct PreparedScene {
    Scene scene;
    io::SceneInputs inputs;
    PrepareResult prepared;
    VoxelizeResult source;
    VoxelizeResult target;       // empty without a target model
    FidelityResult sourceFidelity;  // how much of each mesh the grid keeps (Fidelity.h)
    FidelityResult targetFidelity;  // (without a target model: all zero)
    ResolutionSearch search;        // with "auto", or when a mesh loses thin features
    std::vector<std::string> warnings;  // "file: what", one line each, for the CLI
    double loadSeconds = 0.0, prepareSeconds = 0.0, voxelizeSeconds = 0.0, fidelitySeconds = 0.0;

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
    bool fidelity = true;         // measure each mesh's fidelity, and search a resolution that keeps a lossy one
};

// The second level (Refine.h) of a segmentation of this scene: the target model (or the
// target skeleton's capsules), the parts' transforms, their bone centres in S as sites.
RefineResult refineScene(const PreparedScene& scene, const SegmentResult& segmentation, const RefineOptions& options);

// The planning options a run of this scene uses (its planning settings, its scale and
// sagittal plane, the source lattice's voxel size), with `seed` as the planner seed.
AnimateOptions animateOptionsFor(const PreparedScene& scene, uint64_t seed);

// The scene's preprocessing options (rotation, sagittal plane, file names for messages).
PrepareOptions prepareOptionsFor(const Scene& scene);

// Throws InputError naming the scene file when the memory estimate exceeds the budget, with
// the estimate and a resolution that would fit, before voxelizing. With scene.resolutionAuto
// the resolution comes from keepingResolution (the largest that fits when none keeps) and
// is written into the returned scene. Each mesh's fidelity is measured; one that loses more
// than kThinLostThreshold of its area on thin features gets a warning naming the resolution
// that keeps it.
PreparedScene prepareScene(const Scene& scene, const PrepareSceneOptions& options = {});

}  // namespace transformable
