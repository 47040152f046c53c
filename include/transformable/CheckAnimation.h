// CheckAnimation.h: the independent check of an animation (docs/design.md decision 13).
//
// In: an animation as glTF players see it (keyframe times, each part's world transform per
// keyframe, each part's pivot), the moves' time windows, and a collision checker.
// Out: whether any pair of parts collides at any sampled time, the two ends of every move
// (the source pose and the transformed pose among them) included, with the colliding samples
// counted. Nothing is excused: a pair that overlaps in the transformed pose is a collision.
// The check's own test is the separation checker (Collision.h): two parts collide when their
// voxels overlap and no shift of one voxel, the kerf, takes them apart (a contact within the
// kerf is not a collision; two thin sheets crossing are). The pipeline's planner plans with
// the same test (Animate.h), so what it solves the check finds free up to the states between
// the planner's checked ones (at most two voxels of motion apart).
#pragma once

#include "transformable/Collision.h"

#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace transformable {

// The check's settings, in one place.
struct CheckSettings {
    int contactVoxels = 1;   // the shift that parts which only touch are taken apart by (the kerf; fixed)
    int resampleFactor = 4;  // samples per keyframe interval
};
inline constexpr CheckSettings kCheckSettings{};

struct CheckResult {
    bool collisionFree = true;    // no pair collides at any sample, both ends of every move included
    size_t collisions = 0;        // (time, pair) samples that collide
    size_t inPathCollisions = 0;  // of those, the ones strictly inside a move
    size_t endCollisions = 0;     // of those, the ones at a move's start or end (poses the design holds)
    size_t framesChecked = 0;     // sampled times
    std::vector<std::pair<double, std::pair<int, int>>> first;  // the first few: time and pair
};

// The parts' world transforms at time `t`, interpolated as glTF players do (each pivot's
// position linearly, the rotation by slerp); clamped to the first and last keyframes.
std::vector<RigidTransform> sampleAnimation(const std::vector<double>& times,
                                            const std::vector<std::vector<RigidTransform>>& poses,
                                            const std::vector<Vec3>& pivots, double t);

// The parts as the check sees them: each part mesh voxelized on its own, on a lattice in phase
// with `lattice` (the source's: a shell one voxel thick stays one voxel thick), by
// crossing parity when the parts are hollow (their inner walls face their hollows, which the
// winding test would fill). The planner and the check of `run` and `check DIR` all probe
// these, so they test the shape the user sees in the exported meshes. A part thinner than a
// voxel everywhere has an empty solid and is listed in `thin`. `names` name the parts in
// errors (InputError for any other problem with a mesh).
struct CheckSolids {
    std::vector<Solid> solids;  // one per part
    std::vector<int> thin;      // parts thinner than a voxel: not probed
};
CheckSolids voxelizeParts(const std::vector<TriangleMesh>& meshes, const VoxelLattice& lattice, bool hollow,
                          const std::vector<std::string>& names);

// The check's test (the separation checker), from a labeled solid or one solid per part.
std::unique_ptr<CollisionChecker> makeCheckChecker(const Solid& source, const Labeling& labeling);
std::unique_ptr<CollisionChecker> makeCheckChecker(const std::vector<Solid>& parts);

// The times the check samples: `factor` per keyframe interval (its start and evenly
// between), from the first keyframe to the last, that one included. The planner checks
// its baked moves at the same times.
std::vector<double> checkSampleTimes(const std::vector<double>& times, int factor = kCheckSettings.resampleFactor);

// Samples the animation `factor` times finer than its keyframes, from its first keyframe to
// its last, and tests every pair with `checker` at every sample. `segments` (the moves'
// [start, end] windows) only sort the colliding samples into those inside a move and those
// at its ends.
CheckResult checkAnimation(const std::vector<double>& times, const std::vector<std::vector<RigidTransform>>& poses,
                           const std::vector<Vec3>& pivots, const std::vector<std::pair<double, double>>& segments,
                           const CollisionChecker& checker, int factor = kCheckSettings.resampleFactor);

// A finished animation checked from its part meshes alone, as `check DIR` does: the meshes
// voxelized again (voxelizeParts), every pair at every sample (checkAnimation), and the
// transformed pose measured with no pair excused (measurePoseOverlap).
struct DesignCheck {
    CheckSolids parts;    // the meshes as the check probes them
    CheckResult check;
    PoseOverlap endPose;  // of the last keyframe
};
DesignCheck checkDesign(const std::vector<TriangleMesh>& meshes, const VoxelLattice& lattice, bool hollow,
                        const std::vector<std::string>& names, const std::vector<double>& times,
                        const std::vector<std::vector<RigidTransform>>& poses, const std::vector<Vec3>& pivots,
                        const std::vector<std::pair<double, double>>& segments);

}  // namespace transformable
