// Segment.h: optimal segmentation by simulated annealing (paper 4.2, docs/design.md decision 7)
// and the paper's naive baseline (paper 5.2).
//
// In: the voxelized source (and target), the target skeleton T and its embedded copy S0
// (Prepare.h), the sagittal plane, the source bounding box and Ds. Out: the optimized
// skeleton S, its labeling (one part per real bone), the objective terms, the energy
// history and the run's statistics. One seeded engine drives every random choice, mapped
// to floats by our own code, so a seed gives the same result on any thread count.
#pragma once

#include "transformable/Objective.h"

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace transformable {

enum class SegmentStatus { MaxIterations, EnergyThreshold, Stale, TimeLimit, Cancelled };
const char* toString(SegmentStatus s);

struct SegmentProgress {
    long long iteration = 0;       // iterations done
    long long maxIterations = 0;   // Imax
    double energy = 0.0;           // current state's energy
    double best = 0.0;             // lowest energy so far
    double temperature = 0.0;
    double seconds = 0.0;          // since the start
};

struct SegmentOptions {
    ObjectiveOptions objective;                 // weights, volume mode, terms, sites
    SegmentMethod method = SegmentMethod::Annealing;  // annealing or the naive baseline
    long long maxIterations = 4000;             // Imax
    double energyThreshold = 0.0;               // stop once the best energy is below this
    uint64_t seed = 1;                          // seed of the one random engine
    double startTemperature = 0.7;              // paper 4.2
    double moveRadius = 0.05;                   // initial move radius, as a fraction of Ds
    double timeLimitSeconds = 0.0;              // stop after this long (0: no limit)
    // Called after every iteration; return false to stop (status Cancelled).
    std::function<bool(const SegmentProgress&)> progress;
};

struct SegmentInput {
    const Solid* source = nullptr;    // Ms, voxelized
    const Solid* target = nullptr;    // Mt (optional)
    Skeleton embedded;                // S0, the start
    Skeleton target_skeleton;         // T
    Plane plane;                      // sagittal plane
    Box3 sourceBounds;                // joints stay inside
    double ds = 0.0;                  // source bounding-box diagonal
};

struct EnergyRow {
    long long iteration = 0;
    double energy = 0.0, best = 0.0, temperature = 0.0;
    bool accepted = false;
    double candidate = 0.0;  // energy of the proposed state (NaN when the move was invalid)
};

struct SegmentResult {
    Skeleton skeleton;                 // S at the best energy
    Labeling labeling;                 // its parts (one per real bone, in bone order)
    std::vector<int> bones;            // real bone of each part
    std::vector<RigidTransform> transforms;  // Ti of each part
    ObjectiveTerms terms;              // at the best energy
    double initialEnergy = 0.0;        // of S0
    long long iterations = 0;
    SegmentStatus status = SegmentStatus::MaxIterations;
    double seconds = 0.0;
    double secondsPerIteration = 0.0;
    std::vector<EnergyRow> history;    // one row per iteration (row 0: S0)
    QualityMetrics quality;
};

SegmentResult segment(const SegmentInput& input, const SegmentOptions& options = {});

namespace internal {
// Paper 4.2's temperature after one iteration: -7/Imax, +70/Imax on a new minimum, never
// below zero.
double nextTemperature(double t, bool newMinimum, long long maxIterations);
// Paper eq. 2 and 3: Δ = min((e - emin)/|emin|, 1); accept when Δ < 0, else with exp(-Δ/t).
double acceptanceProbability(double energy, double minimum, double temperature);
// The engine's uniform float in [0, 1): the top 53 bits of a 64-bit draw.
double uniform01(uint64_t draw);
}  // namespace internal

}  // namespace transformable
