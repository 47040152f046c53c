// LatticeSampling.h (internal): point probes into a Solid's lattice, shared by the volume
// queries and the objective.
#pragma once

#include "transformable/Voxelize.h"

#include <cmath>

namespace transformable::internal {

// The voxel of lattice l holding point p as (i, j, k); false off the lattice.
inline bool voxelAt(const VoxelLattice& l, double px, double py, double pz, int& i, int& j, int& k) {
    const double inv = 1.0 / l.h;
    const double fx = (px - l.origin.x) * inv + 0.5, fy = (py - l.origin.y) * inv + 0.5, fz = (pz - l.origin.z) * inv + 0.5;
    // Negative coordinates are outside anyway, so truncation serves as floor.
    if (!(fx >= 0.0 && fy >= 0.0 && fz >= 0.0)) return false;
    i = int(fx), j = int(fy), k = int(fz);
    return i < l.nx && j < l.ny && k < l.nz;
}

// Lattice index of the voxel containing p, or -1 outside the lattice.
inline long long voxelAt(const VoxelLattice& l, double px, double py, double pz) {
    int i, j, k;
    return voxelAt(l, px, py, pz, i, j, k) ? (long long)l.index(i, j, k) : -1;
}

// Trilinear occupancy in fixed point (0..kFullOccupancy), 0 outside the lattice.
inline uint32_t sampleFixed(const Solid& s, double px, double py, double pz) {
    const VoxelLattice& l = s.lattice;
    const double inv = 1.0 / l.h;
    const double fx = (px - l.origin.x) * inv, fy = (py - l.origin.y) * inv, fz = (pz - l.origin.z) * inv;
    const int i = int(std::floor(fx)), j = int(std::floor(fy)), k = int(std::floor(fz));
    if (i < -1 || j < -1 || k < -1 || i >= l.nx || j >= l.ny || k >= l.nz) return 0;
    const double tx = fx - i, ty = fy - j, tz = fz - k;
    double acc = 0.0;
    for (int c = 0; c < 8; ++c) {
        const int a = i + (c & 1), b = j + ((c >> 1) & 1), d = k + ((c >> 2) & 1);
        if (a < 0 || b < 0 || d < 0 || a >= l.nx || b >= l.ny || d >= l.nz) continue;
        const double w = (c & 1 ? tx : 1 - tx) * (c & 2 ? ty : 1 - ty) * (c & 4 ? tz : 1 - tz);
        acc += w * s.occupancy[l.index(a, b, d)];
    }
    return uint32_t(std::lround(acc));
}

// The voxel-index box [lo, hi] of the voxels whose centres lie in `b` (empty when lo > hi).
struct IndexBox {
    int lo[3] = {0, 0, 0}, hi[3] = {-1, -1, -1};
    static IndexBox of(const VoxelLattice& l, const Box3& b) {
        IndexBox r;
        if (b.empty()) return r;
        for (int a = 0; a < 3; ++a) {
            r.lo[a] = int(std::ceil((b.min[a] - l.origin[a]) / l.h - 1e-6));
            r.hi[a] = int(std::floor((b.max[a] - l.origin[a]) / l.h + 1e-6));
        }
        return r;
    }
    static IndexBox whole(const VoxelLattice& l) {
        IndexBox r;
        r.hi[0] = l.nx - 1;
        r.hi[1] = l.ny - 1;
        r.hi[2] = l.nz - 1;
        return r;
    }
};

// A rigid map from world points into a lattice's voxel coordinates, in float: u = A p + b,
// shifted by half a voxel so that truncation picks the voxel whose centre is nearest.
struct LatticeMap {
    float a[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0}, b[3] = {0, 0, 0};
    static LatticeMap of(const RigidTransform& t, const VoxelLattice& l) {
        LatticeMap m;
        const double inv = 1.0 / l.h;
        for (int r = 0; r < 3; ++r) {
            for (int c = 0; c < 3; ++c) m.a[3 * r + c] = float(t.rotation[c][r] * inv);  // glm is column-major
            m.b[r] = float((t.translation[r] - l.origin[r]) * inv + 0.5);
        }
        return m;
    }
    // For each of m points: the lattice index of the voxel containing the mapped point when
    // that voxel lies in `box` (which must lie inside the lattice `l`, whose voxel count must
    // fit in 31 bits), else -1. Returns the number of hits.
    size_t voxelsIn(const float* x, const float* y, const float* z, size_t m, const IndexBox& box,
                    const VoxelLattice& l, int32_t* out) const;
};

// Calls f(neighbour index) for each of the six face neighbours of lattice voxel `idx` that
// lie inside the lattice; returns how many lie outside it.
template <class F>
inline int forEachFaceNeighbour(const VoxelLattice& l, size_t idx, F&& f) {
    const auto ijk = l.ijk(idx);
    const long long off[6] = {1, -1, l.nx, -(long long)l.nx, (long long)l.nx * l.ny, -(long long)l.nx * l.ny};
    int outside = 0;
    for (int a = 0; a < 6; ++a) {
        const int axis = a / 2, dir = a % 2 ? -1 : 1;
        const int q = ijk[size_t(axis)] + dir;
        if (q < 0 || q >= (axis == 0 ? l.nx : axis == 1 ? l.ny : l.nz)) {
            ++outside;
            continue;
        }
        f(size_t((long long)idx + off[a]));
    }
    return outside;
}

// Calls f(v, i, j, k) for the solid's voxels v in [begin, end) with their lattice
// coordinates, in order. The voxels lie in lattice order, so a row's coordinates are found
// once (two divisions) and each voxel in it costs a subtraction.
template <class F>
inline void forEachVoxelIjk(const Solid& s, size_t begin, size_t end, F&& f) {
    const size_t nx = size_t(s.lattice.nx), ny = size_t(s.lattice.ny);
    size_t rowStart = 0, rowEnd = 0;
    int j = 0, k = 0;
    for (size_t v = begin; v < end; ++v) {
        const size_t idx = s.voxel[v];
        if (idx >= rowEnd || idx < rowStart) {
            const size_t row = idx / nx;
            rowStart = row * nx;
            rowEnd = rowStart + nx;
            j = int(row % ny);
            k = int(row / ny);
        }
        f(v, int(idx - rowStart), j, k);
    }
}

// Whether some occupied voxel lies on the lattice's outermost layer (where a face neighbour
// would fall off the lattice): the surface tests that read neighbours unchecked need none.
bool touchesBorder(const Solid& s);  // in parallel (Volume.cpp)

// A surface voxel of a solid: occupied voxel v is less than half inside, or a face neighbour
// is (or lies off the lattice).
inline bool onSurface(const Solid& s, size_t v) {
    const uint16_t half = uint16_t((kFullOccupancy + 1) / 2);
    if (s.weight[v] < half) return true;
    bool beside = false;
    if (forEachFaceNeighbour(s.lattice, s.voxel[v], [&](size_t u) { beside = beside || s.occupancy[u] < half; }) > 0) return true;
    return beside;
}

}  // namespace transformable::internal
