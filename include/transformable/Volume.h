// Volume.h: volume queries on voxel solids, the engine behind Q1 to Q3 and level 1.
//
// In: Solids from Voxelize.h (all in source coordinates), sites, cylinders and rigid
// transforms. Out: volumes in world units. Everything is evaluated at voxel centres; no
// mesh is ever re-voxelized here. Sums are integer (16-bit occupancies), so results do
// not depend on the number of threads. The BoundingBox mode reproduces the paper's
// approximation: every solid is replaced by its axis-aligned bounding box (a transformed
// part by the box around its transformed bounding box); V(Ms) stays exact.
#pragma once

#include "transformable/Choices.h"
#include "transformable/Geometry.h"
#include "transformable/Voxelize.h"

#include <cstdint>
#include <vector>

namespace transformable {


// Occupancy of `solid` at p, trilinear between voxel centres (0 outside the lattice).
float sampleOccupancy(const Solid& solid, const Vec3& p);

// V(solid).
double volume(const Solid& solid);

// The voxels of `solid` whose entry in `select` (one per occupied voxel) equals `value`, as a
// solid on the same lattice (occupancies, lists and bounds).
Solid selectVoxels(const Solid& solid, const std::vector<int16_t>& select, int16_t value);

struct OverlapResult {
    double intersection = 0.0;  // V(A ∩ T(B))
    double difference = 0.0;    // V(A − T(B))
};
// B is moved by `transformB` (rotation about B's coordinate origin, then translation).
OverlapResult overlap(const Solid& a, const Solid& b, const RigidTransform& transformB = {},
                      VolumeMode mode = VolumeMode::Exact);

// Voronoi labeling of a solid's occupied voxels by the nearest of k sites. A site is a point
// (a == b) or a segment from a to b (distance to the segment).
struct Site {
    Vec3 a{0.0};
    Vec3 b{0.0};
};

struct Labeling {
    std::vector<uint16_t> label;     // per occupied voxel of the solid
    std::vector<uint16_t> dense;     // per lattice voxel: label + 1, 0 where unoccupied
    std::vector<uint64_t> weight;    // per label: sum of occupancy weights
    std::vector<Box3> bounds;        // per label: box of its voxels (voxel faces)
    size_t labels() const { return weight.size(); }
    double volume(size_t l, const Solid& s) const {
        return double(weight[l]) / kFullOccupancy * s.lattice.voxelVolume();
    }
};

// Fills `out` (reusing its storage). At most 65534 sites.
void labelVoronoi(const Solid& solid, const std::vector<Site>& sites, Labeling& out);

struct Cylinder {
    Vec3 a{0.0}, b{0.0};  // axis end points
    double radius = 0.0;
};
// The bone cylinder of the paper: radius = length / 6.
Cylinder boneCylinder(const Vec3& a, const Vec3& b);

struct PartFigures {
    double sourceVolume = 0.0;        // V(Ms)
    std::vector<double> volume;       // V(Pi)
    std::vector<double> inCylinder;   // V(Pi ∩ Ci)
    std::vector<double> outCylinder;  // V(Pi − Ci)
    std::vector<double> inTarget;     // V(Ti(Pi) ∩ Mt) (0 without a target)
    std::vector<double> overlap;      // n x n, row-major: V(Ti(Pi) ∩ Tj(Pj)), 0 on the diagonal
    size_t probes = 0;                // point probes made (exact mode)
};

struct PartQuery {
    const Solid* source = nullptr;              // Ms
    const Labeling* labeling = nullptr;         // its parts
    std::vector<Cylinder> cylinders;            // Ci, one per part (may be empty: no Q1 figures)
    std::vector<RigidTransform> transforms;     // Ti, one per part (may be empty: no Q2/Q3)
    const Solid* target = nullptr;              // Mt (optional)
    VolumeMode mode = VolumeMode::Exact;
};

PartFigures measureParts(const PartQuery& query);

}  // namespace transformable
