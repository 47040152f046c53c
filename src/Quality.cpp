#include "transformable/Quality.h"

#include "transformable/Refine.h"

#include "FigureFrame.h"
#include "LatticeSampling.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace transformable {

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

// The design and its target sampled on a lattice aligned with the figure's axes (decision 15).
struct Sampled {
    enum : uint8_t { kModel = 1, kTarget = 2, kOverlap = 4 };
    VoxelLattice grid;           // (i, j, k) along left-right, up, front
    std::vector<uint8_t> cell;   // per grid voxel: kModel, kTarget, kOverlap bits
    bool empty = true;
};

Sampled sample(const QualityInput& in) {
    const Solid& kept = *in.kept;
    const Labeling& lab = *in.labeling;
    const size_t n = lab.labels();
    Sampled out;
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
    if (all.empty()) return out;
    out.empty = false;
    out.grid = VoxelLattice::covering(all, kept.lattice.h, 1);
    const VoxelLattice& grid = out.grid;
    std::vector<RigidTransform> back(n);
    for (size_t i = 0; i < n; ++i) back[i] = in.transforms[i].inverse();
    out.cell.assign(grid.count(), 0);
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
                uint8_t m = count >= 1 ? Sampled::kModel : 0;
                if (count >= 2) m |= Sampled::kOverlap;
                if (in.target && internal::sampleFixed(*in.target, y.x, y.y, y.z) >= kHalf) m |= Sampled::kTarget;
                out.cell[grid.index(i, j, k)] = m;
            }
    });
    return out;
}

// The three projections of the sampled cells, rows from the top.
SilhouetteViews project(const Sampled& s) {
    SilhouetteViews v;
    if (s.empty) return v;
    const VoxelLattice& g = s.grid;
    auto shape = [](SilhouetteView& view, int w, int h) {
        view.width = w;
        view.height = h;
        view.pixel.assign(size_t(w) * size_t(h), 0);
    };
    shape(v.front, g.nx, g.ny);
    shape(v.side, g.nz, g.ny);
    shape(v.top, g.nx, g.nz);
    for (int k = 0; k < g.nz; ++k)
        for (int j = 0; j < g.ny; ++j)
            for (int i = 0; i < g.nx; ++i) {
                const uint8_t bits = s.cell[g.index(i, j, k)] & (Sampled::kModel | Sampled::kTarget);
                if (!bits) continue;
                v.front.pixel[size_t(g.ny - 1 - j) * size_t(g.nx) + size_t(i)] |= bits;
                v.side.pixel[size_t(g.ny - 1 - j) * size_t(g.nz) + size_t(k)] |= bits;
                v.top.pixel[size_t(g.nz - 1 - k) * size_t(g.nx) + size_t(i)] |= bits;
            }
    return v;
}

// `what`: the caller, for the message.
void checkInput(const QualityInput& in, const char* what) {
    if (!in.source || !in.kept || !in.labeling)
        throw std::invalid_argument(std::string(what) + ": source, kept solid and labeling are required");
    if (in.transforms.size() != in.labeling->labels()) throw std::invalid_argument(std::string(what) + ": one transform per part");
}

}  // namespace

double SilhouetteView::iou() const {
    size_t both = 0, either = 0;
    for (uint8_t p : pixel) {
        both += p == (kModel | kTarget);
        either += p != 0;
    }
    return either ? double(both) / double(either) : 1.0;
}

SilhouetteViews silhouetteViews(const QualityInput& in) {
    checkInput(in, "silhouetteViews");
    return project(sample(in));
}

DesignQuality measureDesign(const QualityInput& in) {
    checkInput(in, "measureDesign");
    const Solid& kept = *in.kept;
    const Labeling& lab = *in.labeling;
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

    const Sampled s = sample(in);
    if (s.empty) return q;
    size_t model = 0, target = 0, both = 0, overlap = 0;
    for (uint8_t m : s.cell) {
        if (!m) continue;
        const bool a = m & Sampled::kModel, b = m & Sampled::kTarget;
        model += a;
        target += b;
        both += a && b;
        overlap += (m & Sampled::kOverlap) != 0;
    }
    size_t partVoxels = 0;
    for (size_t v = 0; v < kept.size(); ++v) partVoxels += kept.weight[v] >= kHalf;
    q.endPoseOverlapFraction = partVoxels ? double(overlap) / double(partVoxels) : 0.0;
    if (in.target) {
        q.targetPrecision = model ? double(both) / double(model) : 0.0;
        q.targetRecall = target ? double(both) / double(target) : 0.0;
        const size_t either = model + target - both;
        q.targetIou = either ? double(both) / double(either) : 0.0;
        const SilhouetteViews v = project(s);
        q.silhouette.front = v.front.iou();
        q.silhouette.side = v.side.iou();
        q.silhouette.top = v.top.iou();
    }
    return q;
}

}  // namespace transformable
