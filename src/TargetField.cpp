#include "TargetField.h"

#include "DistanceTransform.h"
#include "FigureFrame.h"
#include "LatticeSampling.h"

#include <tbb/parallel_for.h>

#include <algorithm>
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
    std::vector<float> feature(G.count(), internal::kFarSquared);
    tbb::parallel_for(0, G.nz, [&](int k) {
        for (int j = 0; j < G.ny; ++j)
            for (int i = 0; i < G.nx; ++i) {
                const Vec3 p = G.centre(i, j, k);
                bool inside = false;
                if (target)
                    inside = internal::sampleFixed(*target, p.x, p.y, p.z) >= (kFullOccupancy + 1) / 2;
                else
                    for (size_t b = 0; b < n && !inside; ++b) inside = segmentDistance(p, bone[b].first, bone[b].second) <= radius[b];
                if (inside) feature[G.index(i, j, k)] = 0.0f;
            }
    });
    // With regionThickness > 0 and a target model, each bone's thickness is the target's depth
    // along the middle half of the bone (the median of nine samples) times regionThickness,
    // and a voxel belongs to the bone whose thickened surface is nearest (docs/design.md
    // decision 16).
    std::vector<double> thickness(n, 0.0);
    if (regionThickness > 0.0 && target) {
        std::vector<float> depth(G.count(), internal::kFarSquared);  // from the voxels outside
        for (size_t c = 0; c < G.count(); ++c)
            if (feature[c] != 0.0f) depth[c] = 0.0f;
        internal::squaredDistanceTransform(depth, G.nx, G.ny, G.nz);
        for (size_t b = 0; b < n; ++b) {
            std::vector<double> samples;
            for (int s = 0; s < 9; ++s) {
                const Vec3 p = bone[b].first + (0.25 + 0.5 * s / 8.0) * (bone[b].second - bone[b].first);
                const long long c = voxelAt(G, p.x, p.y, p.z);
                samples.push_back(c < 0 ? 0.0 : h * std::sqrt(double(depth[size_t(c)])));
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
    f.outside.resize(G.count());
    for (size_t c = 0; c < G.count(); ++c) f.outside[c] = std::sqrt(feature[c]);
    return f;
}

void addSilhouettes(TargetField& f, const Vec3& leftRight, const Vec3& up) {
    const VoxelLattice& G = f.grid;
    const FigureFrame frame = figureFrame(leftRight, up);
    const Vec3 &ex = frame.x, &ey = frame.y, &ez = frame.z;
    // Figure-frame coordinates in voxels, offset so that every voxel of the lattice projects
    // into [0, extent) on each axis.
    const Vec3 corner = G.centre(0, 0, 0), far = G.centre(G.nx - 1, G.ny - 1, G.nz - 1);
    double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
    for (int c = 0; c < 8; ++c) {
        const Vec3 p(c & 1 ? far.x : corner.x, c & 2 ? far.y : corner.y, c & 4 ? far.z : corner.z);
        const double q[3] = {glm::dot(p, ex), glm::dot(p, ey), glm::dot(p, ez)};
        for (int a = 0; a < 3; ++a) {
            lo[a] = std::min(lo[a], q[a]);
            hi[a] = std::max(hi[a], q[a]);
        }
    }
    int extent[3];
    for (int a = 0; a < 3; ++a) extent[a] = int((hi[a] - lo[a]) / G.h) + 2;
    auto pixel = [&](const Vec3& p, int a, int b) {
        const double q[3] = {glm::dot(p, ex), glm::dot(p, ey), glm::dot(p, ez)};
        const int u = int((q[a] - lo[a]) / G.h + 0.5), v = int((q[b] - lo[b]) / G.h + 0.5);
        return size_t(v) * size_t(extent[a]) + size_t(u);
    };
    std::vector<char> front(size_t(extent[0]) * size_t(extent[1]), 0), side(size_t(extent[2]) * size_t(extent[1]), 0);
    for (int k = 0; k < G.nz; ++k)
        for (int j = 0; j < G.ny; ++j)
            for (int i = 0; i < G.nx; ++i) {
                const size_t c = G.index(i, j, k);
                if (f.outside[c] > 0.0f) continue;
                const Vec3 p = G.centre(i, j, k);
                front[pixel(p, 0, 1)] = 1;
                side[pixel(p, 2, 1)] = 1;
            }
    f.missed.assign(G.count(), 0);
    f.pixel[0].assign(G.count(), -1);
    f.pixel[1].assign(G.count(), -1);
    tbb::parallel_for(0, G.nz, [&](int k) {
        for (int j = 0; j < G.ny; ++j)
            for (int i = 0; i < G.nx; ++i) {
                const Vec3 p = G.centre(i, j, k);
                const size_t c = G.index(i, j, k), pf = pixel(p, 0, 1), ps = pixel(p, 2, 1);
                f.missed[c] = uint8_t(!front[pf] + !side[ps]);
                f.pixel[0][c] = int32_t(pf);
                f.pixel[1][c] = int32_t(ps);
            }
    });
    f.silhouette[0] = std::move(front);
    f.silhouette[1] = std::move(side);
}

}  // namespace transformable::internal
