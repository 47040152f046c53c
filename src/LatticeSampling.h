// LatticeSampling.h (internal): point probes into a Solid's lattice, shared by the volume
// queries and the objective.
#pragma once

#include "transformable/Voxelize.h"

#include <cmath>

namespace transformable::internal {

// Lattice index of the voxel containing p, or -1 outside the lattice.
inline long long voxelAt(const VoxelLattice& l, double px, double py, double pz) {
    const double inv = 1.0 / l.h;
    const double fx = (px - l.origin.x) * inv + 0.5, fy = (py - l.origin.y) * inv + 0.5, fz = (pz - l.origin.z) * inv + 0.5;
    // Negative coordinates are outside anyway, so truncation serves as floor.
    if (!(fx >= 0.0 && fy >= 0.0 && fz >= 0.0)) return -1;
    const int i = int(fx), j = int(fy), k = int(fz);
    if (i >= l.nx || j >= l.ny || k >= l.nz) return -1;
    return (long long)l.index(i, j, k);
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
    // fit in 31 bits), else -1. Returns the number of hits. Branch-free, so it vectorizes.
    size_t voxelsIn(const float* x, const float* y, const float* z, size_t m, const IndexBox& box,
                    const VoxelLattice& l, int32_t* out) const {
        const float lo0 = float(box.lo[0]), lo1 = float(box.lo[1]), lo2 = float(box.lo[2]);
        const float hi0 = float(box.hi[0] + 1), hi1 = float(box.hi[1] + 1), hi2 = float(box.hi[2] + 1);
        const float top0 = float(box.hi[0]), top1 = float(box.hi[1]), top2 = float(box.hi[2]);
        const int32_t sy = l.nx, sz = l.nx * l.ny;
        const float a0 = a[0], a1 = a[1], a2 = a[2], a3 = a[3], a4 = a[4], a5 = a[5], a6 = a[6], a7 = a[7], a8 = a[8];
        const float b0 = b[0], b1 = b[1], b2 = b[2];
        int32_t hits = 0;
        for (size_t v = 0; v < m; ++v) {
            const float fx = a0 * x[v] + a1 * y[v] + a2 * z[v] + b0;
            const float fy = a3 * x[v] + a4 * y[v] + a5 * z[v] + b1;
            const float fz = a6 * x[v] + a7 * y[v] + a8 * z[v] + b2;
            const bool in = (fx >= lo0) & (fy >= lo1) & (fz >= lo2) & (fx < hi0) & (fy < hi1) & (fz < hi2);
            // Clamped into the box before truncation, so neither conversion nor index overflows.
            const int32_t i = int32_t(std::min(std::max(fx, lo0), top0));
            const int32_t j = int32_t(std::min(std::max(fy, lo1), top1));
            const int32_t k = int32_t(std::min(std::max(fz, lo2), top2));
            out[v] = in ? k * sz + j * sy + i : -1;
            hits += int32_t(in);
        }
        return size_t(hits);
    }
};

}  // namespace transformable::internal
