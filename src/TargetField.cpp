#include "TargetField.h"

#include "DistanceTransform.h"
#include "FigureFrame.h"
#include "LatticeSampling.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace transformable::internal {

namespace {

double segmentDistance(const Vec3& p, const Vec3& a, const Vec3& b) {
    const Vec3 d = b - a;
    const double L2 = glm::dot(d, d);
    const double t = L2 > 0 ? std::clamp(glm::dot(p - a, d) / L2, 0.0, 1.0) : 0.0;
    return glm::length(p - a - t * d);
}

}  // namespace

float TargetField::distance(const Vec3& p, float far) const {
    const long long c = voxelAt(grid, p.x, p.y, p.z);
    return c < 0 ? far : outside[size_t(c)];
}

TargetField makeTargetField(double h, const Solid* target, const Skeleton& T, const std::vector<int>& bones, double capsuleRadius,
                            double regionThickness) {
    const size_t n = bones.size();
    std::vector<std::pair<Vec3, Vec3>> bone(n);
    std::vector<double> radius(n);
    Box3 box;
    for (size_t i = 0; i < n; ++i) {
        const Bone& b = T.bones[size_t(bones[i])];
        bone[i] = {T.joints[size_t(b.from)].position, T.joints[size_t(b.to)].position};
        radius[i] = std::max(2.0 * h, capsuleRadius * glm::length(bone[i].second - bone[i].first));
        box.extend(glm::min(bone[i].first, bone[i].second) - Vec3(radius[i]));
        box.extend(glm::max(bone[i].first, bone[i].second) + Vec3(radius[i]));
    }
    if (target) box = target->bounds;
    const Vec3 size = box.max - box.min;
    const int margin = std::max(6, int(0.25 * std::max({size.x, size.y, size.z}) / h));
    TargetField f;
    f.grid = VoxelLattice::covering(box, h, margin);
    const VoxelLattice& G = f.grid;
    // The lattice is mostly margin (the car's target at 1.6: 8.3 M voxels): every array here
    // is fresh memory, and its page faults cost as much as the work, so each is made once.
    std::vector<float> feature(G.count(), internal::kFarSquared);
    std::vector<std::array<int, 6>> slice(size_t(G.nz));  // per z: the inside voxels' i and j range, and k
    tbb::parallel_for(0, G.nz, [&](int k) {
        std::array<int, 6> r = {G.nx, -1, G.ny, -1, G.nz, -1};
        for (int j = 0; j < G.ny; ++j)
            for (int i = 0; i < G.nx; ++i) {
                const Vec3 p = G.centre(i, j, k);
                bool inside = false;
                if (target)
                    inside = internal::sampleFixed(*target, p.x, p.y, p.z) >= (kFullOccupancy + 1) / 2;
                else
                    for (size_t b = 0; b < n && !inside; ++b) inside = segmentDistance(p, bone[b].first, bone[b].second) <= radius[b];
                if (!inside) continue;
                feature[G.index(i, j, k)] = 0.0f;
                r = {std::min(r[0], i), std::max(r[1], i), std::min(r[2], j), std::max(r[3], j), std::min(r[4], k), std::max(r[5], k)};
            }
        slice[size_t(k)] = r;
    });
    for (const auto& r : slice)
        for (int a = 0; a < 3; ++a) {
            f.insideLo[a] = std::min(f.insideLo[a], r[size_t(2 * a)]);
            f.insideHi[a] = std::max(f.insideHi[a], r[size_t(2 * a + 1)]);
        }
    // With regionThickness > 0 and a target model, each bone's thickness is the target's depth
    // along the middle half of the bone (the median of nine samples) times regionThickness,
    // and a voxel belongs to the bone whose thickened surface is nearest (docs/design.md
    // decision 16). The depth is the distance to the nearest voxel outside the target: found
    // within the target's box and a ring of one voxel around it, all outside, since a nearer
    // outside voxel beyond the ring would have one at most as far on the ring.
    std::vector<double> thickness(n, 0.0);
    if (regionThickness > 0.0 && target && !f.empty()) {
        int lo[3], dim[3];
        const int N[3] = {G.nx, G.ny, G.nz};
        for (int a = 0; a < 3; ++a) {
            lo[a] = std::max(0, f.insideLo[a] - 1);
            dim[a] = std::min(N[a] - 1, f.insideHi[a] + 1) - lo[a] + 1;
        }
        auto sub = [&](int i, int j, int k) { return (size_t(k - lo[2]) * size_t(dim[1]) + size_t(j - lo[1])) * size_t(dim[0]) + size_t(i - lo[0]); };
        std::vector<float> depth(size_t(dim[0]) * size_t(dim[1]) * size_t(dim[2]));
        for (int k = lo[2]; k < lo[2] + dim[2]; ++k)
            for (int j = lo[1]; j < lo[1] + dim[1]; ++j)
                for (int i = lo[0]; i < lo[0] + dim[0]; ++i)
                    depth[sub(i, j, k)] = feature[G.index(i, j, k)] != 0.0f ? 0.0f : internal::kFarSquared;
        internal::squaredDistanceTransform(depth, dim[0], dim[1], dim[2]);
        for (size_t b = 0; b < n; ++b) {
            std::vector<double> samples;
            for (int s = 0; s < 9; ++s) {
                const Vec3 p = bone[b].first + (0.25 + 0.5 * s / 8.0) * (bone[b].second - bone[b].first);
                const long long c = voxelAt(G, p.x, p.y, p.z);
                double d = 0.0;  // outside the box: outside the target
                if (c >= 0) {
                    const auto q = G.ijk(size_t(c));
                    bool in = true;
                    for (int a = 0; a < 3; ++a) in = in && q[size_t(a)] >= lo[a] && q[size_t(a)] < lo[a] + dim[a];
                    if (in) d = h * std::sqrt(double(depth[sub(q[0], q[1], q[2])]));
                }
                samples.push_back(d);
            }
            std::nth_element(samples.begin(), samples.begin() + 4, samples.end());
            thickness[b] = regionThickness * samples[4];
        }
    }
    f.region.assign(G.count(), 0);
    tbb::parallel_for(0, G.nz, [&](int k) {
        for (int j = 0; j < G.ny; ++j)
            for (int i = 0; i < G.nx; ++i) {
                const Vec3 p = G.centre(i, j, k);
                double best = std::numeric_limits<double>::infinity();
                size_t nearest = 0;
                for (size_t b = 0; b < n; ++b) {
                    const double d = segmentDistance(p, bone[b].first, bone[b].second) - thickness[b];
                    if (d < best) {
                        best = d;
                        nearest = b;
                    }
                }
                f.region[G.index(i, j, k)] = uint8_t(nearest);
            }
    });
    internal::squaredDistanceTransform(feature, G.nx, G.ny, G.nz);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, feature.size(), size_t(1) << 16), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t c = r.begin(); c < r.end(); ++c) feature[c] = std::sqrt(feature[c]);
    });
    f.outside = std::move(feature);
    return f;
}

void TargetField::pixelsOf(int i, int j, int k, int32_t out[2]) const {
    const Vec3 p = grid.centre(i, j, k);
    const double q[3] = {glm::dot(p, view.axis[0]), glm::dot(p, view.axis[1]), glm::dot(p, view.axis[2])};
    const int u0 = int((q[0] - view.lo[0]) / grid.h + 0.5), u2 = int((q[2] - view.lo[2]) / grid.h + 0.5);
    const int v = int((q[1] - view.lo[1]) / grid.h + 0.5);
    out[0] = int32_t(size_t(v) * size_t(view.extent[0]) + size_t(u0));
    out[1] = int32_t(size_t(v) * size_t(view.extent[2]) + size_t(u2));
}

void addSilhouettes(TargetField& f, const Vec3& leftRight, const Vec3& up) {
    const VoxelLattice& G = f.grid;
    const FigureFrame frame = figureFrame(leftRight, up);
    f.view.axis[0] = frame.x;
    f.view.axis[1] = frame.y;
    f.view.axis[2] = frame.z;
    // Figure-frame coordinates in voxels, offset so that every voxel of the lattice projects
    // into [0, extent) on each axis.
    const Vec3 corner = G.centre(0, 0, 0), far = G.centre(G.nx - 1, G.ny - 1, G.nz - 1);
    double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
    for (int c = 0; c < 8; ++c) {
        const Vec3 p(c & 1 ? far.x : corner.x, c & 2 ? far.y : corner.y, c & 4 ? far.z : corner.z);
        const double q[3] = {glm::dot(p, frame.x), glm::dot(p, frame.y), glm::dot(p, frame.z)};
        for (int a = 0; a < 3; ++a) {
            lo[a] = std::min(lo[a], q[a]);
            hi[a] = std::max(hi[a], q[a]);
        }
    }
    for (int a = 0; a < 3; ++a) {
        f.view.lo[a] = lo[a];
        f.view.extent[a] = int((hi[a] - lo[a]) / G.h) + 2;
    }
    std::vector<char> front(size_t(f.view.extent[0]) * size_t(f.view.extent[1]), 0),
        side(size_t(f.view.extent[2]) * size_t(f.view.extent[1]), 0);
    for (int k = f.insideLo[2]; k <= f.insideHi[2]; ++k)
        for (int j = f.insideLo[1]; j <= f.insideHi[1]; ++j)
            for (int i = f.insideLo[0]; i <= f.insideHi[0]; ++i) {
                if (f.outside[G.index(i, j, k)] > 0.0f) continue;
                int32_t px[2];
                f.pixelsOf(i, j, k, px);
                front[size_t(px[0])] = 1;
                side[size_t(px[1])] = 1;
            }
    f.missed.assign(G.count(), 0);
    tbb::parallel_for(0, G.nz, [&](int k) {
        for (int j = 0; j < G.ny; ++j)
            for (int i = 0; i < G.nx; ++i) {
                int32_t px[2];
                f.pixelsOf(i, j, k, px);
                f.missed[G.index(i, j, k)] = uint8_t(!front[size_t(px[0])] + !side[size_t(px[1])]);
            }
    });
    f.silhouette[0] = std::move(front);
    f.silhouette[1] = std::move(side);
}

}  // namespace transformable::internal
