#include "transformable/Volume.h"

#include "PartProbes.h"
#include "Simd.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace transformable {

using internal::sampleFixed;

// Branch-free, so it vectorizes.
TRANSFORMABLE_AVX2_CLONES
size_t internal::LatticeMap::voxelsIn(const float* x, const float* y, const float* z, size_t m, const IndexBox& box,
                                      const VoxelLattice& l, int32_t* out) const {
    const float a0 = a[0], a1 = a[1], a2 = a[2], a3 = a[3], a4 = a[4], a5 = a[5], a6 = a[6], a7 = a[7], a8 = a[8];
    const float b0 = b[0], b1 = b[1], b2 = b[2];
    const float lo0 = float(box.lo[0]), lo1 = float(box.lo[1]), lo2 = float(box.lo[2]);
    const float hi0 = float(box.hi[0] + 1), hi1 = float(box.hi[1] + 1), hi2 = float(box.hi[2] + 1);
    const float top0 = float(box.hi[0]), top1 = float(box.hi[1]), top2 = float(box.hi[2]);
    const int32_t sy = l.nx, sz = l.nx * l.ny;
    int32_t hits = 0;
    for (size_t v = 0; v < m; ++v) {
        const float fx = a0 * x[v] + a1 * y[v] + a2 * z[v] + b0;
        const float fy = a3 * x[v] + a4 * y[v] + a5 * z[v] + b1;
        const float fz = a6 * x[v] + a7 * y[v] + a8 * z[v] + b2;
        const bool in = (fx >= lo0) & (fy >= lo1) & (fz >= lo2) & (fx < hi0) & (fy < hi1) & (fz < hi2);
        // Clamped into the box before truncation, so neither conversion nor index overflows
        // (std::max(lo, NaN) is lo: a NaN point is a miss, not undefined behaviour).
        const int32_t i = int32_t(std::min(top0, std::max(lo0, fx)));
        const int32_t j = int32_t(std::min(top1, std::max(lo1, fy)));
        const int32_t k = int32_t(std::min(top2, std::max(lo2, fz)));
        out[v] = in ? k * sz + j * sy + i : -1;
        hits += int32_t(in);
    }
    return size_t(hits);
}

bool internal::touchesBorder(const Solid& s) {
    const VoxelLattice& l = s.lattice;
    return tbb::parallel_reduce(
        tbb::blocked_range<size_t>(0, s.size(), 1 << 16), false,
        [&](const tbb::blocked_range<size_t>& r, bool found) {
            if (found) return true;
            forEachVoxelIjk(s, r.begin(), r.end(), [&](size_t, int i, int j, int k) {
                found = found || i == 0 || j == 0 || k == 0 || i == l.nx - 1 || j == l.ny - 1 || k == l.nz - 1;
            });
            return found;
        },
        [](bool a, bool b) { return a || b; });
}

double internal::boxOverlapVolume(const Box3& a, const Box3& b) {
    if (a.empty() || b.empty()) return 0.0;
    const double dx = std::min(a.max.x, b.max.x) - std::max(a.min.x, b.min.x);
    const double dy = std::min(a.max.y, b.max.y) - std::max(a.min.y, b.min.y);
    const double dz = std::min(a.max.z, b.max.z) - std::max(a.min.z, b.min.z);
    return dx > 0 && dy > 0 && dz > 0 ? dx * dy * dz : 0.0;
}

namespace {

using internal::boxOverlapVolume;
constexpr size_t kBlock = 2048;  // voxels per parallel task

Box3 cylinderBox(const Cylinder& c) {
    // Exact axis-aligned box of a capped cylinder.
    const Vec3 d = c.b - c.a;
    const double len2 = glm::dot(d, d);
    Vec3 e(c.radius);
    if (len2 > 0) {
        for (int k = 0; k < 3; ++k) e[k] = c.radius * std::sqrt(std::max(0.0, 1.0 - d[k] * d[k] / len2));
    }
    Box3 r;
    r.extend(glm::min(c.a, c.b) - e);
    r.extend(glm::max(c.a, c.b) + e);
    return r;
}

}  // namespace

float sampleOccupancy(const Solid& s, const Vec3& p) { return float(sampleFixed(s, p.x, p.y, p.z)) / kFullOccupancy; }

double volume(const Solid& s) { return s.volume(); }

OverlapResult overlap(const Solid& a, const Solid& b, const RigidTransform& tb, VolumeMode mode) {
    OverlapResult r;
    const double va = a.volume();
    if (mode == VolumeMode::BoundingBox) {
        const Box3 ba = a.bounds, bb = transformedBox(b.bounds, tb);
        r.intersection = boxOverlapVolume(ba, bb);
        r.difference = ba.volume() - r.intersection;
        return r;
    }
    const RigidTransform inv = tb.inverse();
    const uint64_t sum = tbb::parallel_reduce(
        tbb::blocked_range<size_t>(0, a.size(), kBlock), uint64_t(0),
        [&](const tbb::blocked_range<size_t>& range, uint64_t acc) {
            for (size_t i = range.begin(); i != range.end(); ++i) {
                const Vec3 p = inv.apply(Vec3(a.x[i], a.y[i], a.z[i]));
                const uint32_t ob = sampleFixed(b, p.x, p.y, p.z);
                acc += std::min<uint32_t>(a.weight[i], ob);
            }
            return acc;
        },
        [](uint64_t x, uint64_t y) { return x + y; });
    r.intersection = double(sum) / kFullOccupancy * a.lattice.voxelVolume();
    r.difference = va - r.intersection;
    return r;
}

internal::FloatSites internal::floatSites(const std::vector<Site>& sites) {
    const size_t k = sites.size();
    FloatSites f;
    for (auto* v : {&f.ax, &f.ay, &f.az, &f.dx, &f.dy, &f.dz, &f.inv}) v->resize(k);
    for (size_t i = 0; i < k; ++i) {
        f.ax[i] = float(sites[i].a.x);
        f.ay[i] = float(sites[i].a.y);
        f.az[i] = float(sites[i].a.z);
        const Vec3 d = sites[i].b - sites[i].a;
        f.dx[i] = float(d.x);
        f.dy[i] = float(d.y);
        f.dz[i] = float(d.z);
        const double dd = glm::dot(d, d);
        f.inv[i] = dd > 0 ? float(1.0 / dd) : 0.0f;
    }
    return f;
}

// Site-outer, voxel-inner: the inner loops vectorize.
TRANSFORMABLE_AVX2_CLONES
void internal::nearestSites(const float* X, const float* Y, const float* Z, size_t m, const FloatSites& f, float* best,
                            uint32_t* lab) {
    for (size_t v = 0; v < m; ++v) {
        best[v] = std::numeric_limits<float>::infinity();
        lab[v] = 0;
    }
    for (size_t i = 0; i < f.size(); ++i) {
        const float sx = f.ax[i], sy = f.ay[i], sz = f.az[i], ex = f.dx[i], ey = f.dy[i], ez = f.dz[i], si = f.inv[i];
        const uint32_t li = uint32_t(i);
        if (si == 0.0f) {
            // A point site: plain squared distance.
            for (size_t v = 0; v < m; ++v) {
                const float px = X[v] - sx, py = Y[v] - sy, pz = Z[v] - sz;
                const float d2 = px * px + py * py + pz * pz;
                const float b = best[v];
                const uint32_t l = lab[v];
                lab[v] = d2 < b ? li : l;
                best[v] = std::min(d2, b);
            }
            continue;
        }
        for (size_t v = 0; v < m; ++v) {
            const float px = X[v] - sx, py = Y[v] - sy, pz = Z[v] - sz;
            float t = (px * ex + py * ey + pz * ez) * si;
            t = std::min(std::max(t, 0.0f), 1.0f);
            const float qx = px - t * ex, qy = py - t * ey, qz = pz - t * ez;
            const float d2 = qx * qx + qy * qy + qz * qz;
            const float b = best[v];
            const uint32_t l = lab[v];
            lab[v] = d2 < b ? li : l;
            best[v] = std::min(d2, b);
        }
    }
}

void labelVoronoi(const Solid& s, const std::vector<Site>& sites, Labeling& out) {
    const size_t k = sites.size();
    if (k == 0 || k > 65534) throw std::invalid_argument("labelVoronoi: need 1 to 65534 sites");
    const size_t n = s.size();
    out.label.resize(n);
    if (out.dense.size() != s.lattice.count()) out.dense.assign(s.lattice.count(), 0);
    const internal::FloatSites fs = internal::floatSites(sites);
    struct Partial {
        std::vector<uint64_t> weight;
        std::vector<std::array<float, 6>> box;  // min xyz, max xyz of voxel centres
    };
    const float inf = std::numeric_limits<float>::infinity();
    auto emptyPartial = [&] {
        Partial p;
        p.weight.assign(k, 0);
        p.box.assign(k, {inf, inf, inf, -inf, -inf, -inf});
        return p;
    };
    const Partial total = tbb::parallel_reduce(
        tbb::blocked_range<size_t>(0, n, kBlock), emptyPartial(),
        [&](const tbb::blocked_range<size_t>& range, Partial acc) {
            float best[kBlock];
            uint32_t lab[kBlock];
            // The partitioner may hand out more than kBlock voxels: work in sub-blocks.
            for (size_t b0 = range.begin(); b0 < range.end(); b0 += kBlock) {
            const size_t m = std::min(kBlock, range.end() - b0);
            const float* X = s.x.data() + b0;
            const float* Y = s.y.data() + b0;
            const float* Z = s.z.data() + b0;
            internal::nearestSites(X, Y, Z, m, fs, best, lab);
            // Accumulate runs of equal labels in registers; flush a run into its label.
            uint32_t runLabel = lab[0];
            uint64_t runWeight = 0;
            float lo[3] = {inf, inf, inf}, hi[3] = {-inf, -inf, -inf};
            auto flush = [&] {
                acc.weight[runLabel] += runWeight;
                auto& bx = acc.box[runLabel];
                for (int c = 0; c < 3; ++c) {
                    bx[size_t(c)] = std::min(bx[size_t(c)], lo[c]);
                    bx[size_t(c) + 3] = std::max(bx[size_t(c) + 3], hi[c]);
                }
            };
            for (size_t v = 0; v < m; ++v) {
                const size_t idx = b0 + v;
                const uint32_t l = lab[v];
                out.label[idx] = uint16_t(l);
                out.dense[s.voxel[idx]] = uint16_t(l + 1);
                if (l != runLabel) {
                    flush();
                    runLabel = l;
                    runWeight = 0;
                    lo[0] = lo[1] = lo[2] = inf;
                    hi[0] = hi[1] = hi[2] = -inf;
                }
                runWeight += s.weight[idx];
                lo[0] = std::min(lo[0], X[v]);
                lo[1] = std::min(lo[1], Y[v]);
                lo[2] = std::min(lo[2], Z[v]);
                hi[0] = std::max(hi[0], X[v]);
                hi[1] = std::max(hi[1], Y[v]);
                hi[2] = std::max(hi[2], Z[v]);
            }
            if (m > 0) flush();
            }
            return acc;
        },
        [&](Partial a, const Partial& b) {
            for (size_t i = 0; i < k; ++i) {
                a.weight[i] += b.weight[i];
                for (int c = 0; c < 3; ++c) a.box[i][c] = std::min(a.box[i][c], b.box[i][c]);
                for (int c = 3; c < 6; ++c) a.box[i][c] = std::max(a.box[i][c], b.box[i][c]);
            }
            return a;
        });
    out.weight = total.weight;
    out.bounds.assign(k, Box3());
    const double hh = 0.5 * s.lattice.h;
    for (size_t i = 0; i < k; ++i) {
        if (total.weight[i] == 0) continue;
        const auto& bx = total.box[i];
        out.bounds[i].extend(Vec3(bx[0] - hh, bx[1] - hh, bx[2] - hh));
        out.bounds[i].extend(Vec3(bx[3] + hh, bx[4] + hh, bx[5] + hh));
    }
}

Cylinder boneCylinder(const Vec3& a, const Vec3& b) { return Cylinder{a, b, glm::length(b - a) / 6.0}; }

Solid selectVoxels(const Solid& s, const std::vector<int16_t>& select, int16_t value) {
    if (select.size() != s.size()) throw std::invalid_argument("selectVoxels: one entry per occupied voxel");
    Solid k;
    k.lattice = s.lattice;
    k.occupancy.assign(s.lattice.count(), 0);
    k.insideTest = s.insideTest;
    const double hh = 0.5 * s.lattice.h;
    for (size_t v = 0; v < s.size(); ++v) {
        if (select[v] != value) continue;
        k.occupancy[s.voxel[v]] = s.weight[v];
        k.x.push_back(s.x[v]);
        k.y.push_back(s.y[v]);
        k.z.push_back(s.z[v]);
        k.weight.push_back(s.weight[v]);
        k.voxel.push_back(s.voxel[v]);
        k.weightSum += s.weight[v];
        if (s.weight[v] >= (kFullOccupancy + 1) / 2) ++k.interiorVoxels;
        const Vec3 c(s.x[v], s.y[v], s.z[v]);
        k.bounds.extend(c - Vec3(hh));
        k.bounds.extend(c + Vec3(hh));
    }
    return k;
}

internal::FloatCylinder internal::floatCylinder(const Cylinder& c) {
    const Vec3 d = c.b - c.a;
    const double dd = glm::dot(d, d);
    return {float(c.a.x), float(c.a.y), float(c.a.z), float(d.x), float(d.y), float(d.z),
            dd > 0 ? float(1.0 / dd) : 0.0f, float(c.radius * c.radius)};
}

// The weight of m voxels (X, Y, Z, weights W) inside the cylinder c: a branch-free loop.
uint32_t internal::cylinderWeight(const FloatCylinder& c, const float* X, const float* Y, const float* Z, const uint16_t* W,
                        size_t m) {
    const float cax = c.ax, cay = c.ay, caz = c.az, cdx = c.dx, cdy = c.dy, cdz = c.dz, inv = c.inv, r2 = c.r2;
    uint32_t in = 0;  // at most 2048 full weights: no overflow
    for (size_t v = 0; v < m; ++v) {
        const float ax = X[v] - cax, ay = Y[v] - cay, az = Z[v] - caz;
        const float t = (ax * cdx + ay * cdy + az * cdz) * inv;
        const float rx = ax - t * cdx, ry = ay - t * cdy, rz = az - t * cdz;
        const bool inside = (t >= 0.0f) & (t <= 1.0f) & (rx * rx + ry * ry + rz * rz <= r2);
        in += uint32_t(W[v]) * uint32_t(inside);
    }
    return in;
}

TRANSFORMABLE_AVX2_CLONES
internal::ChunkBox internal::chunkBox(const float* X, const float* Y, const float* Z, size_t m) {
    ChunkBox b{{X[0], Y[0], Z[0]}, {X[0], Y[0], Z[0]}};
    for (size_t v = 1; v < m; ++v) {
        b.lo[0] = std::min(b.lo[0], X[v]);
        b.lo[1] = std::min(b.lo[1], Y[v]);
        b.lo[2] = std::min(b.lo[2], Z[v]);
        b.hi[0] = std::max(b.hi[0], X[v]);
        b.hi[1] = std::max(b.hi[1], Y[v]);
        b.hi[2] = std::max(b.hi[2], Z[v]);
    }
    return b;
}

// Whether a point of `box` can map into the voxel box `to`: the mapped box (centre and
// half extents through |A|, in double) widened by a voxel against float rounding. Never
// false for a chunk voxelsIn would hit.
bool internal::mayHit(const LatticeMap& map, const ChunkBox& box, const IndexBox& to) {
    double c[3], e[3];
    for (int a = 0; a < 3; ++a) {
        c[a] = 0.5 * (double(box.lo[a]) + double(box.hi[a]));
        e[a] = 0.5 * (double(box.hi[a]) - double(box.lo[a]));
    }
    for (int r = 0; r < 3; ++r) {
        double mc = double(map.b[r]), me = 1.0;
        for (int k = 0; k < 3; ++k) {
            mc += double(map.a[3 * r + k]) * c[k];
            me += std::abs(double(map.a[3 * r + k])) * e[k];
        }
        if (mc + me < double(to.lo[r]) || mc - me >= double(to.hi[r] + 1)) return false;
    }
    return true;
}

uint64_t internal::targetWeight(const LatticeMap& map, const float* X, const float* Y, const float* Z, const uint16_t* W,
                                size_t m, const Solid& target, int32_t* hit) {
    // Nearest-voxel occupancy: the lattices share their phase (Voxelize alignTo).
    map.voxelsIn(X, Y, Z, m, IndexBox::whole(target.lattice), target.lattice, hit);
    uint64_t in = 0;
    for (size_t v = 0; v < m; ++v)
        if (hit[v] >= 0) in += std::min<uint32_t>(W[v], target.occupancy[size_t(hit[v])]);
    return in;
}

uint64_t internal::pairWeight(const LatticeMap& map, const float* X, const float* Y, const float* Z, const uint16_t* W,
                              size_t m, const IndexBox& box, const Solid& source, const Labeling& labeling, size_t j,
                              int32_t* hit, uint64_t& probes) {
    if (map.voxelsIn(X, Y, Z, m, box, source.lattice, hit) == 0) return 0;
    uint64_t in = 0;
    for (size_t v = 0; v < m; ++v) {
        if (hit[v] < 0) continue;
        ++probes;
        if (labeling.dense[size_t(hit[v])] == j + 1) in += std::min<uint32_t>(W[v], source.occupancy[size_t(hit[v])]);
    }
    return in;
}

namespace {

// The bounding-box mode of measureParts: every figure from the parts' boxes (moverBox: the
// boxes moved by the transforms).
void measurePartBoxes(const PartQuery& q, const std::vector<Box3>& moverBox, PartFigures& f) {
    const Labeling& lab = *q.labeling;
    const size_t n = lab.labels();
    const bool cyl = !q.cylinders.empty(), moved = !q.transforms.empty();
    const Box3 targetBox = q.target ? q.target->bounds : Box3();
    for (size_t i = 0; i < n; ++i) {
        f.volume[i] = lab.bounds[i].volume();
        if (cyl) {
            f.inCylinder[i] = boxOverlapVolume(lab.bounds[i], cylinderBox(q.cylinders[i]));
            f.outCylinder[i] = f.volume[i] - f.inCylinder[i];
        }
        if (moved) {
            if (q.target) f.inTarget[i] = boxOverlapVolume(moverBox[i], targetBox);
            for (size_t j = 0; j < n; ++j)
                if (j != i) f.overlap[i * n + j] = boxOverlapVolume(moverBox[i], moverBox[j]);
        }
    }
}

using internal::ChunkBox;
using internal::chunkBox;
using internal::cylinderWeight;
using internal::mayHit;
using internal::kCullChunk;

// What the exact mode's probe loops read: the pairs that can overlap and their maps, the
// maps into the target, the parts' voxel boxes and the cylinders in float.
struct ProbePlan {
    std::vector<std::vector<uint16_t>> partners;
    std::vector<internal::LatticeMap> pairMap, targetMap;
    std::vector<internal::IndexBox> partBox;
    std::vector<internal::FloatCylinder> cylinders;
    std::vector<ChunkBox> cylinderBox;  // each cylinder's box, widened by a voxel
};

// Which pairs can overlap at all. V(Ti(Pi) ∩ Tj(Pj)) is symmetric: probe i < j only,
// each voxel of Pi mapped by Tj^-1 Ti straight into the source lattice, where it must
// fall inside Pj's voxel box before its label is read.
ProbePlan planProbes(const PartQuery& q, const std::vector<Box3>& moverBox) {
    const Solid& s = *q.source;
    const Labeling& lab = *q.labeling;
    const size_t n = lab.labels();
    const bool cyl = !q.cylinders.empty(), moved = !q.transforms.empty();
    ProbePlan plan;
    plan.partners.resize(n);
    plan.pairMap.resize(moved ? n * n : 0);
    plan.targetMap.resize(moved && q.target ? n : 0);
    plan.partBox.resize(n);
    for (size_t j = 0; j < n; ++j) plan.partBox[j] = internal::IndexBox::of(s.lattice, lab.bounds[j]);
    if (moved)
        for (size_t i = 0; i < n; ++i) {
            if (q.target) plan.targetMap[i] = internal::LatticeMap::of(q.transforms[i], q.target->lattice);
            for (size_t j = i + 1; j < n; ++j) {
                if (!(boxOverlapVolume(moverBox[i], moverBox[j]) > 0.0)) continue;
                plan.partners[i].push_back(uint16_t(j));
                plan.pairMap[i * n + j] = internal::LatticeMap::of(q.transforms[i].then(q.transforms[j].inverse()), s.lattice);
            }
        }
    plan.cylinders.resize(cyl ? n : 0);
    plan.cylinderBox.resize(cyl ? n : 0);
    for (size_t i = 0; cyl && i < n; ++i) {
        plan.cylinders[i] = internal::floatCylinder(q.cylinders[i]);
        const Box3 b = cylinderBox(q.cylinders[i]);
        ChunkBox& cb = plan.cylinderBox[i];
        for (int a = 0; a < 3; ++a) {
            cb.lo[a] = float(b.min[a] - s.lattice.h);
            cb.hi[a] = float(b.max[a] + s.lattice.h);
        }
    }
    return plan;
}

// The exact mode's sums, in occupancy units: per part in its cylinder and in the target,
// per pair i < j (row-major, n x n) in each other; and the probes made.
struct ProbeSums {
    std::vector<uint64_t> inCyl, inTarget, pair;
    uint64_t probes = 0;
};


// The run of m voxels from r0, all of part i, probed into acc: its cylinder, the target
// and each partner's part (hit: scratch for kBlock lattice indices).
void probeRun(const PartQuery& q, const ProbePlan& plan, uint16_t i, size_t r0, size_t m, int32_t* hit, ProbeSums& acc) {
    const Solid& s = *q.source;
    const Labeling& lab = *q.labeling;
    const size_t n = lab.labels();
    const bool cyl = !q.cylinders.empty(), moved = !q.transforms.empty();
    const float* X = s.x.data() + r0;
    const float* Y = s.y.data() + r0;
    const float* Z = s.z.data() + r0;
    const uint16_t* W = s.weight.data() + r0;
    if (moved && q.target) {
        acc.inTarget[i] += internal::targetWeight(plan.targetMap[i], X, Y, Z, W, m, *q.target, hit);
        acc.probes += m;
    }
    if (!cyl && (!moved || plan.partners[i].empty())) return;  // no chunk to cull
    // In chunks: a chunk clear of the cylinder's box (widened by a voxel) has no voxel inside
    // it, and one whose box maps clear of a partner's voxel box cannot hit it, so neither is
    // tested voxel by voxel (most chunks: cylinders are thin, transformed parts overlap little).
    for (size_t c0 = 0; c0 < m; c0 += kCullChunk) {
        const size_t cm = std::min(kCullChunk, m - c0);
        const ChunkBox box = chunkBox(X + c0, Y + c0, Z + c0, cm);
        if (cyl) {
            const ChunkBox& cb = plan.cylinderBox[i];
            bool clear = false;
            for (int a = 0; a < 3; ++a) clear = clear || box.hi[a] < cb.lo[a] || box.lo[a] > cb.hi[a];
            if (!clear) acc.inCyl[i] += cylinderWeight(plan.cylinders[i], X + c0, Y + c0, Z + c0, W + c0, cm);
        }
        if (!moved) continue;
        for (uint16_t j : plan.partners[i]) {
            const internal::LatticeMap& map = plan.pairMap[size_t(i) * n + j];
            if (!mayHit(map, box, plan.partBox[j])) continue;
            acc.pair[size_t(i) * n + j] +=
                internal::pairWeight(map, X + c0, Y + c0, Z + c0, W + c0, cm, plan.partBox[j], s, lab, j, hit, acc.probes);
        }
    }
}

// The exact mode's sums over every voxel of the source, in parallel.
ProbeSums sumProbes(const PartQuery& q, const ProbePlan& plan) {
    const Solid& s = *q.source;
    const Labeling& lab = *q.labeling;
    const size_t n = lab.labels();
    auto zero = [&] {
        ProbeSums z;
        z.inCyl.assign(n, 0);
        z.inTarget.assign(n, 0);
        z.pair.assign(n * n, 0);
        return z;
    };
    return tbb::parallel_reduce(
        tbb::blocked_range<size_t>(0, s.size(), kBlock), zero(),
        [&](const tbb::blocked_range<size_t>& range, ProbeSums acc) {
            // Runs of voxels with one label: the mapping and box tests of a run are
            // branch-free loops the compiler vectorizes; only hits read the lattices.
            int32_t hit[kBlock];
            for (size_t r0 = range.begin(); r0 < range.end();) {
                const uint16_t i = lab.label[r0];
                size_t r1 = r0 + 1;
                while (r1 < range.end() && r1 - r0 < kBlock && lab.label[r1] == i) ++r1;
                probeRun(q, plan, i, r0, r1 - r0, hit, acc);
                r0 = r1;
            }
            return acc;
        },
        [&](ProbeSums a, const ProbeSums& b) {
            for (size_t i = 0; i < n; ++i) {
                a.inCyl[i] += b.inCyl[i];
                a.inTarget[i] += b.inTarget[i];
            }
            for (size_t i = 0; i < n * n; ++i) a.pair[i] += b.pair[i];
            a.probes += b.probes;
            return a;
        });
}

}  // namespace

PartFigures measureParts(const PartQuery& q) {
    if (!q.source || !q.labeling) throw std::invalid_argument("measureParts: source and labeling are required");
    const Solid& s = *q.source;
    const Labeling& lab = *q.labeling;
    const size_t n = lab.labels();
    if (!q.cylinders.empty() && q.cylinders.size() != n) throw std::invalid_argument("measureParts: one cylinder per part");
    if (!q.transforms.empty() && q.transforms.size() != n) throw std::invalid_argument("measureParts: one transform per part");
    PartFigures f = internal::emptyFigures(s, n);
    const bool cyl = !q.cylinders.empty(), moved = !q.transforms.empty();

    // Transformed part boxes, for the prefilter and the bbox mode.
    std::vector<Box3> moverBox(n);
    if (moved)
        for (size_t i = 0; i < n; ++i) moverBox[i] = transformedBox(lab.bounds[i], q.transforms[i]);

    if (q.mode == VolumeMode::BoundingBox) {
        measurePartBoxes(q, moverBox, f);
        return f;
    }

    // Lattice indices are 32-bit in the probe loops.
    constexpr size_t kMaxIndexable = size_t(std::numeric_limits<int32_t>::max());
    if (s.lattice.count() > kMaxIndexable || (q.target && q.target->lattice.count() > kMaxIndexable))
        throw std::invalid_argument("measureParts: a lattice has more than 2^31 - 1 voxels");

    const ProbePlan plan = planProbes(q, moverBox);
    const ProbeSums sums = sumProbes(q, plan);
    return internal::exactFigures(s, lab, cyl, sums.inCyl, sums.inTarget, sums.pair, sums.probes);
}

PartFigures internal::emptyFigures(const Solid& s, size_t n) {
    PartFigures f;
    f.sourceVolume = s.volume();
    f.volume.assign(n, 0.0);
    f.inCylinder.assign(n, 0.0);
    f.outCylinder.assign(n, 0.0);
    f.inTarget.assign(n, 0.0);
    f.overlap.assign(n * n, 0.0);
    return f;
}

PartFigures internal::exactFigures(const Solid& s, const Labeling& lab, bool cylinders, const std::vector<uint64_t>& inCyl,
                                   const std::vector<uint64_t>& inTarget, const std::vector<uint64_t>& pair, uint64_t probes) {
    const size_t n = lab.labels();
    const double unit = s.lattice.voxelVolume() / kFullOccupancy;  // the volume of one occupancy unit
    PartFigures f = emptyFigures(s, n);
    for (size_t i = 0; i < n; ++i) {
        f.volume[i] = double(lab.weight[i]) * unit;
        if (cylinders && !inCyl.empty()) {
            f.inCylinder[i] = double(inCyl[i]) * unit;
            f.outCylinder[i] = f.volume[i] - f.inCylinder[i];
        }
        if (!inTarget.empty()) f.inTarget[i] = double(inTarget[i]) * unit;
    }
    if (!pair.empty())
        for (size_t i = 0; i < n; ++i)
            for (size_t j = i + 1; j < n; ++j) f.overlap[i * n + j] = f.overlap[j * n + i] = double(pair[i * n + j]) * unit;
    f.probes = probes;
    return f;
}

}  // namespace transformable
