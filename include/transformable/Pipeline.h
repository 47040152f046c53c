// Pipeline.h: the stages wired together for a scene. prepareScene loads its files,
// preprocesses the target (Prepare.h), voxelizes the source at the scene's resolution and the
// target model on the same lattice. runDesign takes the prepared scene through the rest:
// segmentation (Segment.h), the second level (Refine.h), the design's quality (Quality.h),
// the part meshes (ExtractParts.h), and with planning the kinematics, the animation and its
// check (Animate.h). It writes no file: io/DesignFolder.h writes its result as the output
// folder. The CLI, `batch`, `paper_tables`, the benchmarks and the tests call the same functions.
#pragma once

#include "transformable/Animate.h"
#include "transformable/ExtractParts.h"
#include "transformable/Fidelity.h"
#include "transformable/Prepare.h"
#include "transformable/Quality.h"
#include "transformable/Refine.h"
#include "transformable/Scene.h"
#include "transformable/Segment.h"
#include "transformable/Voxelize.h"
#include "transformable/io/SceneIO.h"

#include <cstdint>
#include <functional>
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
// The second level's options as runDesign refines this scene's designs: its preset and hollow,
// its confine, clear and region_thickness keys, and its placement variant.
RefineOptions refineOptionsFor(const Scene& scene);

// What Quality.h measures a refined design of this scene by: the source, the design's kept
// solid, labels and transforms, the target model (none without one) and the figure's axes.
// It points into both arguments.
QualityInput qualityInputFor(const PreparedScene& scene, const RefineResult& design);

// The annealing options a run of this scene uses (its weights, up axis, volume mode, sites
// and annealing settings), with `seed`; all terms, the annealer, no time limit.
SegmentOptions segmentOptionsFor(const Scene& scene, uint64_t seed);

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

struct RunOptions {
    SegmentMethod method = SegmentMethod::Annealing;  // the annealer, or the naive method's blocks
    unsigned terms = AllTerms;     // objective terms used (`--without` removes some)
    int restarts = 1;              // seeds tried from the scene's (seed, seed + 1, ...), each segmented and refined; the best design is kept
    bool plan = true;              // plan and check the animation (`run`); false: the design alone (`segment`)
    bool parts = true;             // extract the part meshes (always with plan); false: labels and quality alone, for studies
    double timeLimitSeconds = 0.0; // the whole run (0: none); the annealer gets what is left, planning the rest
    int seekAssemblable = 0;       // with refine "place" and unlock_tries > 0: a kept design that cannot be put together is followed by the next placement variants (same annealing), this many at most, and the first that can is kept
    std::function<bool(const SegmentProgress&)> progress;  // the annealer's progress; false cancels
    std::function<bool()> cancelled;               // polled by the planner; true cancels
    std::function<void(const std::string&)> log;   // one line per stage for the CLI's stderr (none: silent)
    std::function<JointPlan(const JointProblem&, const PlannerOptions&)> planJointWith;  // the joint planner (empty: planJoint)
    std::function<std::vector<std::string>(uint64_t variant)> lockedGroupsWith;  // a design's locked groups by its variant, none locked at rest (empty: disassembleGroups and disassembleParts)
};

// Whether a design that cannot be put together is passed over for the next placement variant
// (refine "place" and unlock_tries > 0): by runDesign's redesigns and by the size search.
bool unlocks(const Scene& scene);

// One design tried: by --restarts (scored before planning), or again after planning failed.
struct DesignTry {
    uint64_t seed = 0;
    uint64_t variant = 0;        // RefineOptions::placeVariant it was refined with (restart k: the scene's + k; redesign k: the first design's + k / 2)
    double score = 0.0;          // designScore of its quality
    bool redesign = false;       // made because the designs before it could not be animated
    std::vector<std::string> lockedGroups;  // its DesignQuality::lockedGroups (none: it can be put together)
    std::vector<std::string> lockedAtRest;  // its DesignQuality::lockedAtRest (none: it can be taken apart at rest)
    bool planned = false;        // its animation was planned
    size_t collidingSamples = 0; // ... and the check's colliding samples in it
    bool kept = false;
};

enum class RunStatus { Done, Cancelled };

struct RunResult {
    RunStatus status = RunStatus::Done;
    uint64_t seed = 0;                    // the seed of the design kept (annealer and planner)
    uint64_t placementVariant = 0;        // and its placement variant (DesignTry::variant)
    SegmentResult segmentation;
    RefineResult refined;                 // kept solid, labels and transforms: every part shape below comes from these
    DesignQuality quality;
    std::vector<DesignTry> tries;         // in the order made
    std::vector<std::string> names;       // per part: its bone's name
    PartExtraction parts;                 // the part meshes and distance fields (none without RunOptions::parts or plan)
    double extractSeconds = 0.0;
    // With plan:
    KinematicTree tree;
    CheckSolids checkParts;               // the parts as the planner and the check probe them
    Animation animation;                  // its `check` is the run's check
    PoseOverlap endPose;                  // the transformed pose measured with no pair excused
    double planSeconds = 0.0;             // kinematics, check solids and animation of the design kept
    double seconds = 0.0;                 // all of runDesign
    bool collisionFree() const { return animation.check.collisionFree; }
};

// The end-pose overlap a design should stay within (issue 13's goal): 0.5 % of the part volume.
constexpr double kEndPoseOverlapGoal = 0.005;

// A design's score for --restarts: the mean of its front and side silhouette IoU less twice
// its end-pose overlap; without a target model, minus the overlap; less 1 when the overlap
// exceeds kEndPoseOverlapGoal, so that such a design ranks below every design within it.
// Higher is better. (A lock, DesignQuality::lockedGroups or lockedAtRest, does not count: the
// lock is a sign, not a proof, that planning will fail; see runDesign.)
double designScore(const DesignQuality& quality, bool hasTarget);

// The seed of redesign k (1, 2, ...) after a run from `seed`: mixed, so that it is no other
// run's seed nearby, and below 2^53 so that report.json holds it exactly.
uint64_t redesignSeed(uint64_t seed, int k);

// The pipeline after prepareScene: `options.restarts` designs (segment, refine, measure), the
// best-scoring kept (with unlocking, see below, the best of those that are assemblable, if
// any is); then with planning its animation (Animate.h, with the scene's planning
// attempts). While that animation is not collision-free, the design's own transformed pose
// is (it penetrates nowhere deeper than the kerf; a design that overlaps there is kept as it
// is, unless it was placed, refine "place", for a target model) and the scene's
// planning.redesigns are not used up, a design is made again from redesignSeed and planned
// (after a placement whose transformed pose collides, by the next placement variant); the first collision-free one is kept, else the
// one with the fewest colliding samples (the first on ties). With refine "place" and the
// scene's unlock_tries > 0, a redesign whose design is not assemblable (a joint group locked
// in the transformed pose or a part locked at rest, DesignQuality::assemblable) is not planned: the next placement variant is designed in its
// place, up to unlock_tries times in the run, and a locked first design is planned with one
// attempt rather than the scene's planning.attempts (docs/design.md decision 19). Cancelled by the callbacks:
// status Cancelled, the rest of the result unset.
RunResult runDesign(const PreparedScene& scene, const RunOptions& options = {});

// Sizing the figure for the material (`target.scale: "fit"`, docs/design.md decision 1): the
// scene is prepared and designed (runDesign without planning or part meshes) at each factor
// of `scales` times Ds/Dt, and the factor whose design scores best (sizeScore; the first
// on ties) is chosen. With refine "place" and unlock_tries > 0, a design that can be put
// together is what counts: going down the sizes by score, the first whose design can be is
// chosen, and a size whose design cannot goes on to its next placement variants (up to
// unlock_tries, RunOptions::seekAssemblable) before the next size; a size whose design can
// be put together is taken at once. When none can, the best-scoring size is chosen as
// without. The parts are rigid, so how much of the figure the material can form
// depends on its size (docs/results.md, "The target's size"). Needs a target model
// (InputError otherwise). Cancelled by the options' callbacks: `cancelled` set. A time limit
// in the options bounds the whole search.
struct ScaleSearch {
    std::vector<double> scales;  // the factors tried, in order
    std::vector<double> scores;  // sizeScore of each one's design
    std::vector<char> assemblable;  // ... and whether it can be put together (DesignQuality::assemblable)
    double chosen = 1.0;         // the factor chosen
    uint64_t variant = 0;        // ... and the placement variant of its design (the scene's, or the one the search went on to)
    bool chosenAssemblable = false;  // the chosen design can be put together
    bool cancelled = false;
    double seconds = 0.0;        // the search's time (with options.timeLimitSeconds, the sizes not reached within it are left out)
};
// A design's score among sizes: the mean of its mean front and side silhouette IoU and its
// target IoU (volume), less the end-pose overlap as in designScore. The silhouettes alone
// grow with the figure past the size the material fills (a shell spread thin still covers
// the projections, docs/results.md "Sized and confined"); the volume IoU falls there.
double sizeScore(const DesignQuality& quality);
inline const std::vector<double> kFitScales = {1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6};
ScaleSearch searchTargetScale(const Scene& scene, const RunOptions& options = {},
                              const PrepareSceneOptions& prepareOptions = {},
                              const std::vector<double>& scales = kFitScales);

}  // namespace transformable
