// PartProbes.h (internal): the exact mode's per-voxel arithmetic (nearest sites, cylinder
// tests, chunk culling), shared by labelVoronoi / measureParts and the incremental
// evaluation (Incremental.h), so that both give every voxel the same float results. Every
// file that calls these is compiled with -ffp-contract=off (CMakeLists.txt).
#pragma once

#include "LatticeSampling.h"
#include "transformable/Volume.h"

#include <cstddef>
#include <cstdint>

namespace transformable {
struct PointCloud;
}

namespace transformable::internal {

// The volume of the intersection of two boxes (0 when either is empty).
double boxOverlapVolume(const Box3& a, const Box3& b);

// Sites as float structure of arrays (a point site has inv = 0; a segment runs from a by d,
// with inv = 1 / |d|^2).
struct FloatSites {
    std::vector<float> ax, ay, az, dx, dy, dz, inv;
    size_t size() const { return ax.size(); }
};
FloatSites floatSites(const std::vector<Site>& sites);

// For m points, the nearest of the sites (the lowest index on ties): its index in lab, the
// squared distance in best.
void nearestSites(const float* X, const float* Y, const float* Z, size_t m, const FloatSites& s, float* best,
                  uint32_t* lab);

// A cylinder in float: start a, axis d, 1/|d|^2, radius^2.
struct FloatCylinder {
    float ax, ay, az, dx, dy, dz, inv, r2;
};
FloatCylinder floatCylinder(const Cylinder& c);

// The weight of m voxels (X, Y, Z, weights W) inside the cylinder c (m <= 2048).
uint32_t cylinderWeight(const FloatCylinder& c, const float* X, const float* Y, const float* Z, const uint16_t* W,
                        size_t m);

// Q3's probe: m voxels (X, Y, Z, weights W) mapped by `map` into the target's lattice, the
// sum of min(weight, the target's occupancy at the nearest voxel) (hit: scratch for m).
uint64_t targetWeight(const LatticeMap& map, const float* X, const float* Y, const float* Z, const uint16_t* W,
                      size_t m, const Solid& target, int32_t* hit);

// Q2's probe: m voxels of part i mapped by `map` (T_j^-1 T_i into the source lattice, within
// `box`), the sum of min(weight, occupancy) over those landing on a voxel labelled j; adds
// the hits to `probes` (hit: scratch for m).
uint64_t pairWeight(const LatticeMap& map, const float* X, const float* Y, const float* Z, const uint16_t* W,
                    size_t m, const IndexBox& box, const Solid& source, const Labeling& labeling, size_t j,
                    int32_t* hit, uint64_t& probes);

// A point cloud as the Hausdorff search reads it: `seeds` points scattered over the set
// (every point when it has at most 32), then every point by cell, cell c holding [begin[c],
// end[c]) of cx, cy, cz, with its points' box (an empty cell has begin == end and the empty
// box, lo = +inf and hi = -inf). `points` is the number of points in the cells.
struct CloudView {
    const float *x = nullptr, *y = nullptr, *z = nullptr;
    size_t seeds = 0;
    const float *cx = nullptr, *cy = nullptr, *cz = nullptr;
    size_t points = 0;
    const uint32_t *begin = nullptr, *end = nullptr;
    size_t cells = 0;
    const float *lox = nullptr, *loy = nullptr, *loz = nullptr, *hix = nullptr, *hiy = nullptr, *hiz = nullptr;
    const uint32_t* seedAt = nullptr;  // optional: each seed's index into cx
    const float* first = nullptr;      // optional: a point of the set (x, y, z) to try before the seeds
};
CloudView viewOf(const PointCloud& c);
constexpr long kNoWitness = -1, kFirstPoint = -2;
// transformable::hausdorff on views (which it calls): exact, the same for any order of the
// points, any grouping into cells and any first point; 0 when either is empty. The
// witnesses say which point of a (of b) last raised the search's running maximum in its
// direction: an index into cx, kFirstPoint for the view's first point, or kNoWitness. A
// point that gave the distance once is a good first point when the sets change a little.
double hausdorff(const CloudView& a, const CloudView& b, long* witnessA = nullptr, long* witnessB = nullptr);

// measureParts' figures, all zero, for n parts of the solid s.
PartFigures emptyFigures(const Solid& s, size_t n);
// The exact mode's figures from its integer sums (occupancy units; per part in its cylinder
// and in the target, per pair i < j row-major; empty vectors count as zeros).
PartFigures exactFigures(const Solid& s, const Labeling& labeling, bool cylinders, const std::vector<uint64_t>& inCyl,
                         const std::vector<uint64_t>& inTarget, const std::vector<uint64_t>& pair, uint64_t probes);

// Whether solid voxel v lies on its part's surface: a face neighbour is labelled otherwise
// or unoccupied (read unchecked: the solid must not touch its lattice's border).
inline bool onPartSurface(const Solid& s, const Labeling& labeling, size_t v) {
    const VoxelLattice& l = s.lattice;
    const long long off[6] = {1, -1, l.nx, -(long long)l.nx, (long long)l.nx * l.ny, -(long long)l.nx * l.ny};
    const uint16_t mine = uint16_t(labeling.label[v] + 1);
    const long long idx = s.voxel[v];
    bool surface = false;
    for (long long o : off) surface = surface || labeling.dense[size_t(idx + o)] != mine;
    return surface;
}

constexpr size_t kCullChunk = 128;  // voxels whose joint box is tested before they are mapped

// The box of m > 0 points.
struct ChunkBox {
    float lo[3], hi[3];
};
ChunkBox chunkBox(const float* X, const float* Y, const float* Z, size_t m);

// Whether a point of `box` can map into the voxel box `to` (never false when one does).
bool mayHit(const LatticeMap& map, const ChunkBox& box, const IndexBox& to);

}  // namespace transformable::internal
