#include "transformable/Quality.h"

#include "transformable/Refine.h"

#include "FigureFrame.h"
#include "LatticeSampling.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace transformable {

double maskIou(const std::vector<char>& a, const std::vector<char>& b) {
    if (a.size() != b.size()) throw std::invalid_argument("maskIou: masks of different sizes");
    size_t both = 0, either = 0;
    for (size_t i = 0; i < a.size(); ++i) {
        both += a[i] && b[i];
        either += a[i] || b[i];
    }
    return either ? double(both) / double(either) : 1.0;
}

namespace {

constexpr uint32_t kHalf = (kFullOccupancy + 1) / 2;

// Surface voxels of a solid: occupied, and less than half inside or beside a voxel that is.
double surfaceKept(const Solid& s, const Solid& kept) {
    size_t surface = 0, held = 0;
    for (size_t v = 0; v < s.size(); ++v) {
        if (!internal::onSurface(s, v)) continue;
        ++surface;
        held += kept.occupancy.size() == s.occupancy.size() && kept.occupancy[s.voxel[v]] > 0;
    }
    return surface ? double(held) / double(surface) : 1.0;
}

}  // namespace

DesignQuality measureDesign(const QualityInput& in) {
    if (!in.source || !in.kept || !in.labeling) throw std::invalid_argument("measureDesign: source, kept solid and labeling are required");
    const Solid& kept = *in.kept;
    const Labeling& lab = *in.labeling;
    const size_t n = lab.labels();
    if (in.transforms.size() != n) throw std::invalid_argument("measureDesign: one transform per part");
    DesignQuality q;
    uint64_t partSum = 0, largest = 0;
    for (uint64_t w : lab.weight) {
        partSum += w;
        largest = std::max(largest, w);
    }
    q.partsVolumeFraction = in.source->weightSum ? double(partSum) / double(in.source->weightSum) : 0.0;
    q.largestPartFraction = partSum ? double(largest) / double(partSum) : 0.0;
    q.componentsPerPart = componentsPerPart(kept, lab);
    for (int c : q.componentsPerPart) q.maxComponents = std::max(q.maxComponents, c);
    q.sourceSurfaceKept = surfaceKept(*in.source, kept);

    // The figure's frame: left-right, up, front.
    const internal::FigureFrame frame = internal::figureFrame(in.leftRight, in.up);
    const Vec3 &ex = frame.x, &ey = frame.y, &ez = frame.z;
    auto toFrame = [&](const Vec3& p) { return Vec3(glm::dot(p, ex), glm::dot(p, ey), glm::dot(p, ez)); };
    std::vector<Box3> moved(n);
    Box3 all;
    auto extendCorners = [&](const Box3& b) {
        for (int c = 0; c < 8; ++c)
            all.extend(toFrame(Vec3(c & 1 ? b.max.x : b.min.x, c & 2 ? b.max.y : b.min.y, c & 4 ? b.max.z : b.min.z)));
    };
    for (size_t i = 0; i < n; ++i) {
        if (lab.bounds[i].empty()) continue;
        moved[i] = transformedBox(lab.bounds[i], in.transforms[i]);
        extendCorners(moved[i]);
    }
    if (in.target && !in.target->bounds.empty()) extendCorners(in.target->bounds);
    if (all.empty()) return q;
    const VoxelLattice grid = VoxelLattice::covering(all, kept.lattice.h, 1);
    std::vector<RigidTransform> back(n);
    for (size_t i = 0; i < n; ++i) back[i] = in.transforms[i].inverse();
    enum : uint8_t { kModel = 1, kTarget = 2, kOverlap = 4 };
    std::vector<uint8_t> cell(grid.count(), 0);
    tbb::parallel_for(0, grid.nz, [&](int k) {
        for (int j = 0; j < grid.ny; ++j)
            for (int i = 0; i < grid.nx; ++i) {
                const Vec3 f = grid.centre(i, j, k);
                const Vec3 y = f.x * ex + f.y * ey + f.z * ez;
                int count = 0;
                for (size_t p = 0; p < n && count < 2; ++p) {
                    if (!moved[p].contains(y)) continue;
                    const Vec3 z = back[p].apply(y);
                    const long long idx = internal::voxelAt(kept.lattice, z.x, z.y, z.z);
                    if (idx < 0 || lab.dense[size_t(idx)] != p + 1 || kept.occupancy[size_t(idx)] < kHalf) continue;
                    ++count;
                }
                uint8_t m = count >= 1 ? kModel : 0;
                if (count >= 2) m |= kOverlap;
                if (in.target && internal::sampleFixed(*in.target, y.x, y.y, y.z) >= kHalf) m |= kTarget;
                cell[grid.index(i, j, k)] = m;
            }
    });
    size_t model = 0, target = 0, both = 0, overlap = 0;
    std::vector<char> fm(size_t(grid.nx) * grid.ny, 0), ft(fm.size(), 0);     // front: (i, j)
    std::vector<char> sm(size_t(grid.nz) * grid.ny, 0), st(sm.size(), 0);     // side: (k, j)
    std::vector<char> tm(size_t(grid.nx) * grid.nz, 0), tt(tm.size(), 0);     // top: (i, k)
    for (int k = 0; k < grid.nz; ++k)
        for (int j = 0; j < grid.ny; ++j)
            for (int i = 0; i < grid.nx; ++i) {
                const uint8_t m = cell[grid.index(i, j, k)];
                if (!m) continue;
                const bool a = m & kModel, b = m & kTarget;
                model += a;
                target += b;
                both += a && b;
                overlap += (m & kOverlap) != 0;
                const size_t f = size_t(j) * grid.nx + size_t(i), s = size_t(j) * grid.nz + size_t(k),
                             t = size_t(k) * grid.nx + size_t(i);
                if (a) fm[f] = sm[s] = tm[t] = 1;
                if (b) ft[f] = st[s] = tt[t] = 1;
            }
    size_t partVoxels = 0;
    for (size_t v = 0; v < kept.size(); ++v) partVoxels += kept.weight[v] >= kHalf;
    q.endPoseOverlapFraction = partVoxels ? double(overlap) / double(partVoxels) : 0.0;
    if (in.target) {
        q.targetPrecision = model ? double(both) / double(model) : 0.0;
        q.targetRecall = target ? double(both) / double(target) : 0.0;
        const size_t either = model + target - both;
        q.targetIou = either ? double(both) / double(either) : 0.0;
        q.silhouette.front = maskIou(fm, ft);
        q.silhouette.side = maskIou(sm, st);
        q.silhouette.top = maskIou(tm, tt);
    }
    return q;
}

}  // namespace transformable
