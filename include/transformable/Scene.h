// Scene.h: a scene description (scene.json) with every default, as the stages see it.
//
// Paths are absolute (resolved against the scene file's folder by the reader in
// io/SceneIO.h). docs/scene-format.md documents every key.
#pragma once

#include "transformable/Choices.h"
#include "transformable/Geometry.h"

#include <cstdint>
#include <string>
#include <vector>

namespace transformable {

struct ObjectiveWeights {
    double w1 = 1.6;   // Q1: part inside its bone cylinder
    double w1p = 2.0;  // Q1: part outside its bone cylinder
    double w2 = 1.0;   // Q2: self-collision of transformed parts
    double w3 = 1.7;   // Q3: transformed parts outside the target model (0 without one)
    double w4 = 3.2;   // Q4: short bones
    double w4p = 1.1;  // Q4: skeleton bounding box covering the source
    double w5 = 1.2;   // Q5: gaps between transformed parts (Hausdorff over Ds)
    double w6 = 0.0;   // Q6: surface no part places inside the target (ours; 0 in the paper)
    double w7 = 0.0;   // Q7: 1 - the transformed model's silhouette IoU with the target (ours; 0 in the paper)
};

// The weight profiles: the paper's numbers, and ours for exact volumes (docs/design.md 6b).
ObjectiveWeights weightsFor(WeightProfile profile);

struct AnnealingSettings {
    long long maxIterations = 4000;  // Imax
    double energyThreshold = 0.0;    // stop when the energy falls below this
    uint64_t seed = 1;               // seed of the one random engine
    double moveRadius = 0.05;        // initial joint move radius, as a fraction of Ds
};

struct PlanningSettings {
    double epsRotationDeg = 30.0;  // RRT-Blossom rotation step
    double epsLength = 0.05;       // telescopic step, as a fraction of Ds
    double fps = 30.0;             // keyframe rate of the animation
    long long maxExpansions = 1000;  // RRT-Blossom expansions per joint group: the search's budget
    int attempts = 4;                // whole plans at most, each with its own seed, until the check finds no collision
    int redesigns = 2;               // then, while no plan is collision-free, designs made again from another seed, at most
    double maxSlide = 0.3;           // widest free slide of a joint, as a fraction of Ds, for moves the rod alone does not solve (0: none; 0.1 first)
    bool detach = true;              // a part whose every joint plan fails comes off its joint and goes round the model (AnimateOptions::detach)
};

struct TargetSettings {
    std::string skeleton;              // skeleton file (JSON, BVH or rigged model)
    std::string model;                 // optional target model ("" when none)
    Vec3 rotateDeg{0.0};               // rotation applied to the target, degrees, X then Y then Z
    double scale = 1.0;                // size of the target figure, times the Ds/Dt of docs/design.md decision 1
    bool scaleFit = false;             // "fit": searchTargetScale chooses the size (needs a target model)
    long long maxBones = 0;            // simplify to at most this many real bones (0: keep)
    std::vector<std::string> include;  // joints whose bones become parts (empty: all)
};

struct Scene {
    std::string file;          // the scene file
    std::string name;          // scene name (default: the folder's name)
    std::string source;        // source model file
    TargetSettings target;
    bool planeNormalGiven = false;
    Vec3 planeNormal{1.0, 0.0, 0.0};  // sagittal plane normal (unit)
    bool planePointGiven = false;
    Vec3 planePoint{0.0};             // default: source bounding-box centre
    long long resolution = 128;       // voxels along the longest source bbox side
    bool resolutionAuto = false;      // "auto": the smallest from 64 that keeps thin features (Pipeline.h)
    double voxelSize = 0.0;           // explicit voxel size (0: from resolution)
    VolumeMode volume = VolumeMode::Exact;  // "exact" or "bbox"
    SiteKind sites = SiteKind::Point;       // Voronoi sites: "point" (bone centres) or "segment"
    double kerfVoxels = 1.0;          // gap between parts, in voxels
    RefinePreset refine = RefinePreset::Place;  // second level (Refine.h): "place" (docs/design.md 16), "none", "icm" or "fit"
    double hollowVoxels = 1.0;        // parts may be hollow below this depth, voxels (< 0: solid); measured in docs/results.md
    double confineCost = 20.0;        // with a refined second level: >= 0 keeps each part to its target bone's region at this cost per voxel outside it (RefineOptions::confineCost; < 0: off); measured in docs/results.md
    bool clearKept = true;            // with refine "place": a kept-surface voxel still inside another part at the end is left out (RefineOptions::clearKept)
    double regionThickness = 0.5;     // with refine "place" and a target model: each bone's region reaches this fraction of the target's depth past its surface (RefineOptions::regionThickness; 0: the nearest bone); measured in docs/results.md
    uint64_t placementVariant = 0;    // with refine "place": 0 places each part by its best-scoring map, k > 0 a near-best variant (RefineOptions::placeVariant)
    int unlockTries = 8;              // with refine "place": redesigns with a locked joint group skipped for the next variant, at most this many in a run (runDesign)
    std::string up = "y";             // the source's up axis, "y" or "z"; glTF outputs are converted to Y up
    WeightProfile weightProfile = WeightProfile::Paper;  // "paper" (the paper's numbers) or "design" (docs/design.md 6b)
    ObjectiveWeights weights;          // overrides of the profile's numbers (see weightOverrides)
    std::vector<std::string> weightOverrides;  // the keys the scene's "weights" object set
    AnnealingSettings annealing;
    PlanningSettings planning;
};

// The weights a run uses: the scene's profile, with the numbers the scene's "weights" object
// gave on top.
ObjectiveWeights effectiveWeights(const Scene& scene);

// The source's up axis as a unit vector: +Z for `up: "z"`, else +Y.
Vec3 upAxis(const Scene& scene);

}  // namespace transformable
