// Collision.h: collision queries between rigidly moved parts (docs/design.md decisions 12, 13).
//
// One small, const, thread-safe interface, so that the planner can be tested with a
// trivial checker and checked by an independent one:
//  - the Embree checker: one BVH per part mesh, built once; a query moves part a into b's
//    frame (instancing by the relative transform); the parts collide when an edge of one
//    hits the other's triangles (edge rays both ways) or one lies inside the other (ray
//    parity of one vertex); their bounding boxes prefilter;
//  - the separation checker, the check's test (docs/design.md decision 13): two parts collide
//    when their voxels overlap and no shift of one voxel (the kerf) along any of the 26
//    lattice directions takes them apart, so that two parts that only touch do not collide
//    and two sheets a voxel or two thick that cross each other do;
//  - the voxel checker: probes of one part's voxel centres against the other's voxels on
//    the source lattice, after peeling `layers` voxel layers off each part (so that it
//    reports penetrations deeper than that; blind to parts thinner than 2 * layers + 1
//    voxels), or (makeNearContactChecker) against the part grown by one voxel, so that it
//    also reports near contact.
#pragma once

#include "transformable/Geometry.h"
#include "transformable/Mesh.h"
#include "transformable/Volume.h"
#include "transformable/Voxelize.h"

#include <memory>
#include <utility>
#include <vector>

namespace transformable {

class CollisionChecker {
public:
    virtual ~CollisionChecker() = default;
    virtual size_t parts() const = 0;
    // True when part a moved by ta and part b moved by tb intersect.
    virtual bool collide(int a, const RigidTransform& ta, int b, const RigidTransform& tb) const = 0;
};

std::unique_ptr<CollisionChecker> makeEmbreeChecker(const std::vector<TriangleMesh>& partMeshes);
// One solid per part (each on its own lattice, in phase with the others'); a voxel counts
// when at least half inside.
std::unique_ptr<CollisionChecker> makeSeparationChecker(const std::vector<Solid>& parts);
// `layers`: voxel layers peeled off each part, 0 or more.
std::unique_ptr<CollisionChecker> makeVoxelChecker(const Solid& source, const Labeling& labeling, int layers = 1);
// The voxel checker with each part grown by one voxel instead of peeled, so that parts within
// a voxel of each other collide.
std::unique_ptr<CollisionChecker> makeNearContactChecker(const Solid& source, const Labeling& labeling);
// The same from one solid per part (each voxelized on its own), peeled by `layers` >= 0.
std::unique_ptr<CollisionChecker> makeVoxelChecker(const std::vector<Solid>& parts, int layers = 1);

// How far the parts overlap in one pose, from one solid per part (each on its own lattice):
// every voxel centre of a part at least half inside is taken into each other part's lattice.
struct PoseOverlap {
    double overlapFraction = 0.0;       // (voxels inside another part) / 2 / (all part voxels)
    double maxPenetrationVoxels = 0.0;  // deepest such voxel below the other part's surface, in voxels
    size_t overlappingPairs = 0;        // pairs with at least one voxel inside the other
    size_t inseparablePairs = 0;        // of those, the pairs the separation checker calls colliding
    // No pair that a shift of one voxel does not take apart (the separation checker's test):
    // report.json `end_pose_collision_free`, and what a redesign asks of a design
    // (Pipeline.h). Depth alone cannot say it: a sheet two voxels thick is nowhere deeper
    // than a voxel, yet two such sheets can cross.
    bool collisionFree() const { return inseparablePairs == 0; }
};
PoseOverlap measurePoseOverlap(const std::vector<Solid>& parts, const std::vector<RigidTransform>& pose);

// One solid per part of a labeling (the voxels of each label, on the solid's lattice).
std::vector<Solid> partSolids(const Solid& solid, const Labeling& labeling);

// The pairs (a < b) that collide in `pose` (one transform per part); with `moving`, only
// pairs with at least one moving part.
std::vector<std::pair<int, int>> collidingPairs(const CollisionChecker& checker, const std::vector<RigidTransform>& pose,
                                                const std::vector<char>* moving = nullptr);

}  // namespace transformable
