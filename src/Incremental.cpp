#include "Incremental.h"

#include "transformable/Geometry.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <stdexcept>

#include <sys/mman.h>

namespace transformable::internal {

namespace {

constexpr int kBrick = 8;                 // brick edge in voxels
constexpr size_t kBrickVoxels = 512;      // at most kBrick^3 voxels a brick
constexpr float kInf = std::numeric_limits<float>::infinity();

inline uint64_t bit(size_t i) { return uint64_t(1) << i; }

template <class F>
inline void forEachBit(uint64_t m, F&& f) {
    while (m) {
        const int i = __builtin_ctzll(m);
        f(size_t(i));
        m &= m - 1;
    }
}

// The squared distance from the point (sx, sy, sz) to the box [lo, hi], as nearestSites
// computes a point site's distance: float rounding is monotone, so no voxel of the box lies
// closer (in float) to the site than this bound.
inline float boxDistance2(const float* lo, const float* hi, float sx, float sy, float sz) {
    const float dx = std::max(std::max(lo[0] - sx, sx - hi[0]), 0.0f);
    const float dy = std::max(std::max(lo[1] - sy, sy - hi[1]), 0.0f);
    const float dz = std::max(std::max(lo[2] - sz, sz - hi[2]), 0.0f);
    return dx * dx + dy * dy + dz * dz;
}

// An upper bound of the squared float distance from (sx, sy, sz) to any point of the box
// (its farthest corner's, widened past float rounding).
inline float farthestCorner2(const float* lo, const float* hi, float sx, float sy, float sz) {
    const double dx = std::max(std::abs(double(lo[0]) - sx), std::abs(double(hi[0]) - sx));
    const double dy = std::max(std::abs(double(lo[1]) - sy), std::abs(double(hi[1]) - sy));
    const double dz = std::max(std::abs(double(lo[2]) - sz), std::abs(double(hi[2]) - sz));
    return float((dx * dx + dy * dy + dz * dz) * (1.0 + 1e-5)) + std::numeric_limits<float>::min();
}

// onPartSurface from the labels' lattice: whether the voxel at d (dense: label + 1, 0 where no
// solid voxel is) has a face neighbour (at the six offsets `off`) labelled otherwise. All six
// reads at once, without a short circuit.
inline uint8_t surfaceFlag(const uint16_t* d, const long long* off) {
    return uint8_t((d[off[0]] != d[0]) | (d[off[1]] != d[0]) | (d[off[2]] != d[0]) | (d[off[3]] != d[0]) |
                   (d[off[4]] != d[0]) | (d[off[5]] != d[0]));
}

bool sameSite(const FloatSites& a, size_t i, const FloatSites& b) {
    return a.ax[i] == b.ax[i] && a.ay[i] == b.ay[i] && a.az[i] == b.az[i] && a.dx[i] == b.dx[i] && a.dy[i] == b.dy[i] &&
           a.dz[i] == b.dz[i] && a.inv[i] == b.inv[i];
}

bool sameCylinder(const Cylinder& a, const Cylinder& b) { return a.a == b.a && a.b == b.b && a.radius == b.radius; }

bool sameTransform(const RigidTransform& a, const RigidTransform& b) {
    return a.rotation == b.rotation && a.translation == b.translation;
}

// Sums of a parallel pass, in occupancy units (integers: the same on any thread count).
struct Sums {
    std::vector<uint64_t> inCyl, inTarget, pair;
    uint64_t probes = 0;
    explicit Sums(size_t n = 0) : inCyl(n, 0), inTarget(n, 0), pair(n * n, 0) {}
    void add(const Sums& o) {
        for (size_t i = 0; i < inCyl.size(); ++i) {
            inCyl[i] += o.inCyl[i];
            inTarget[i] += o.inTarget[i];
        }
        for (size_t i = 0; i < pair.size(); ++i) pair[i] += o.pair[i];
        probes += o.probes;
    }
};

// v.assign(n, value) for a large table of a standard vector: its storage advised as
// adviseHugePages says and first touched by a parallel loop (so that both cores take the
// page faults), then filled.
template <class V>
void assignHuge(V& v, size_t n, const typename V::value_type& value) {
    if (v.capacity() < n) {
        V fresh;
        fresh.reserve(n);
        const size_t bytes = n * sizeof(typename V::value_type);
        adviseHugePages(fresh.data(), bytes);
        unsigned char* raw = reinterpret_cast<unsigned char*>(fresh.data());
        tbb::parallel_for(tbb::blocked_range<size_t>(0, bytes, size_t(1) << 21), [&](const tbb::blocked_range<size_t>& r) {
            std::memset(raw + r.begin(), 0, r.size());
        });
        v.swap(fresh);
    }
    v.assign(n, value);
}

}  // namespace

void adviseHugePages(const void* p, size_t bytes) noexcept {
#ifdef MADV_HUGEPAGE
    constexpr uintptr_t kHuge = uintptr_t(1) << 21;
    const uintptr_t lo = (reinterpret_cast<uintptr_t>(p) + kHuge - 1) & ~(kHuge - 1),
                    hi = (reinterpret_cast<uintptr_t>(p) + bytes) & ~(kHuge - 1);
    if (hi > lo) madvise(reinterpret_cast<void*>(lo), hi - lo, MADV_HUGEPAGE);
#else
    (void)p;
    (void)bytes;
#endif
}

// The pending update's undo record.
struct Incremental::Journal {
    bool pending = false;
    std::vector<uint32_t> bricks;  // re-labelled bricks
    std::vector<uint32_t> changed;  // of those, the ones with a relabelled voxel (indices into bricks, mask and pbox)
    std::vector<Relabel> changes;  // the voxels whose label changed
    std::vector<uint64_t> mask;  // per re-labelled brick with a change: its mask and boxes before
    std::vector<float> pbox;
    std::vector<float> maxd;  // every brick's
    std::vector<uint64_t> weight;
    std::vector<Box3> bounds;
    FloatSites sites;
    std::vector<Cylinder> cylinders;
    std::vector<RigidTransform> transforms;
    std::vector<uint64_t> inCyl, inTarget, pair;
    std::vector<char> active;
    std::vector<std::pair<uint32_t, uint8_t>> surf;  // (brick-order voxel, old flag)
    struct CellUndo {
        uint32_t cell, begin, end;
        float box[6];
    };
    struct CloudUndo {
        bool saved = false;
        bool whole = false;  // the part moved: its old cloud is the spare
        size_t pool = 0, cells = 0, live = 0;  // sizes before the update
        std::vector<float> sx, sy, sz;
        std::vector<uint32_t> seedAt;
        std::vector<CellUndo> cells_;  // the cells rebuilt, as they were
    };
    std::vector<CloudUndo> clouds;  // per part
    std::vector<double> h;
    std::vector<int64_t> witness;
};

// A part's surface moved by its transform, one cell per brick holding some of it. The
// cells' points lie in a pool that cells rebuilt while an update is pending are appended
// to, so a rollback only restores the records and shortens the pool.
struct Incremental::PartCloud {
    std::vector<float> x, y, z;                       // the pool: moved points
    std::vector<uint32_t> src;                        // the pool: each point's voxel (brick-order position)
    std::vector<uint32_t> begin, end, brick;          // per cell
    std::vector<float> lox, loy, loz, hix, hiy, hiz;  // per cell: its points' box
    std::vector<float> sx, sy, sz;                    // up to 32 points scattered over the cells
    std::vector<uint32_t> seedAt;                     // their places in the pool
    size_t live = 0;                                  // points in the cells
};

Incremental::Incremental(const Config& config) : c_(config), n_(config.parts), j_(std::make_unique<Journal>()) {
    if (!c_.source) throw std::invalid_argument("Incremental: no source solid");
    if (n_ == 0 || n_ > 64) throw std::invalid_argument("Incremental: 1 to 64 parts");
    const Solid& s = *c_.source;
    const VoxelLattice& l = s.lattice;
    if (l.count() > size_t(std::numeric_limits<int32_t>::max()) ||
        (c_.target && c_.target->lattice.count() > size_t(std::numeric_limits<int32_t>::max())))
        throw std::invalid_argument("Incremental: a lattice has more than 2^31 - 1 voxels");
    if (touchesBorder(s)) throw std::invalid_argument("Incremental: the source touches its lattice's border");
    const size_t N = s.size();
    if (!std::is_sorted(s.voxel.begin(), s.voxel.end()))
        throw std::invalid_argument("Incremental: the solid's voxels are not in lattice order");
    const size_t bnx = size_t(l.nx + kBrick - 1) / kBrick, bny = size_t(l.ny + kBrick - 1) / kBrick,
                 bnz = size_t(l.nz + kBrick - 1) / kBrick;
    // Brick order, by a counting sort per slab of kBrick lattice layers: the voxels lie in
    // lattice order, so a slab's voxels are one stretch, and its bricks (in brick order)
    // take exactly that stretch of positions. The slabs are sorted in parallel; in a brick
    // the voxels keep lattice order. Each voxel is read once and written at its position.
    std::vector<size_t> slab(bnz + 1, N);
    for (size_t bk = 0; bk < bnz; ++bk)
        slab[bk] = size_t(std::lower_bound(s.voxel.begin(), s.voxel.end(), uint32_t(bk * kBrick * size_t(l.nx) * size_t(l.ny))) -
                          s.voxel.begin());
    for (auto* v : {&bv_, &bidx_}) v->resize(N);
    for (auto* v : {&bx_, &by_, &bz_}) v->resize(N);
    bw_.resize(N);
    bloc_.resize(N);
    posAt_.resize(l.count());  // zero: no solid voxel
    std::vector<std::vector<uint32_t>> starts(bnz);  // per slab: its non-empty bricks' first positions
    std::vector<std::vector<float>> boxes(bnz);      // and their voxel boxes, min xyz and max xyz
    tbb::parallel_for(size_t(0), bnz, [&](size_t bk) {
        const size_t v0 = slab[bk], v1 = slab[bk + 1];
        std::vector<uint32_t> fill(bnx * bny + 1, 0);
        auto brickIn = [&](int i, int j) { return size_t(unsigned(j) / kBrick) * bnx + size_t(unsigned(i) / kBrick); };
        forEachVoxelIjk(s, v0, v1, [&](size_t, int i, int j, int) { ++fill[brickIn(i, j) + 1]; });
        std::vector<uint32_t> slot(bnx * bny, 0);  // a non-empty brick's place in the slab's list
        for (size_t c = 0; c < bnx * bny; ++c) {
            if (fill[c + 1]) {
                slot[c] = uint32_t(starts[bk].size());
                starts[bk].push_back(uint32_t(v0 + fill[c]));
            }
            fill[c + 1] += fill[c];
        }
        std::vector<float>& box = boxes[bk];
        for (size_t t = 0; t < starts[bk].size(); ++t) box.insert(box.end(), {kInf, kInf, kInf, -kInf, -kInf, -kInf});
        forEachVoxelIjk(s, v0, v1, [&](size_t v, int i, int j, int k) {
            const size_t c = brickIn(i, j);
            float* q = box.data() + 6 * slot[c];
            for (int a = 0; a < 3; ++a) {
                const float x = a == 0 ? s.x[v] : a == 1 ? s.y[v] : s.z[v];
                q[a] = std::min(q[a], x);
                q[3 + a] = std::max(q[3 + a], x);
            }
            const uint32_t p = uint32_t(v0 + fill[c]++);
            bv_[p] = uint32_t(v);
            bidx_[p] = s.voxel[v];
            bloc_[p] = uint16_t(unsigned(i) % kBrick + kBrick * (unsigned(j) % kBrick) + kBrick * kBrick * (unsigned(k) % kBrick));
            bx_[p] = s.x[v];
            by_[p] = s.y[v];
            bz_[p] = s.z[v];
            bw_[p] = s.weight[v];
            posAt_[s.voxel[v]] = p + 1;
        });
    });
    start_.clear();
    blo_.clear();
    bhi_.clear();
    for (size_t bk = 0; bk < bnz; ++bk) {
        start_.insert(start_.end(), starts[bk].begin(), starts[bk].end());
        for (size_t t = 0; t < starts[bk].size(); ++t) {
            blo_.insert(blo_.end(), boxes[bk].begin() + long(6 * t), boxes[bk].begin() + long(6 * t + 3));
            bhi_.insert(bhi_.end(), boxes[bk].begin() + long(6 * t + 3), boxes[bk].begin() + long(6 * t + 6));
        }
    }
    start_.push_back(uint32_t(N));
    const size_t B = bricks();
    old_.resize(N);  // zero
    if (c_.surfaces) nearStamp_.resize(N);
    if (c_.surfaces) {
        cellOf_.assign(B * n_, -1);
        cellStamp_.assign(B * n_, 0);
        j_->clouds.resize(n_);
    }
}

Incremental::~Incremental() = default;

void Incremental::brickSummary(size_t b, const float* dist) {
    uint64_t m = 0;
    float d = 0.0f;
    float* box = pbox_.data() + b * n_ * 6;
    for (size_t i = 0; i < n_; ++i) {
        box[6 * i + 0] = box[6 * i + 1] = box[6 * i + 2] = kInf;
        box[6 * i + 3] = box[6 * i + 4] = box[6 * i + 5] = -kInf;
    }
    for (uint32_t p = start_[b]; p < start_[b + 1]; ++p) {
        const size_t i = bl_[p];
        m |= bit(i);
        d = std::max(d, dist[p - start_[b]]);
        float* q = box + 6 * i;
        q[0] = std::min(q[0], bx_[p]);
        q[1] = std::min(q[1], by_[p]);
        q[2] = std::min(q[2], bz_[p]);
        q[3] = std::max(q[3], bx_[p]);
        q[4] = std::max(q[4], by_[p]);
        q[5] = std::max(q[5], bz_[p]);
    }
    mask_[b] = m;
    maxd_[b] = d;
}

// The boxes of the given labels from the bricks' boxes, as labelVoronoi makes them.
void Incremental::updateBounds(uint64_t labels) {
    const double hh = 0.5 * c_.source->lattice.h;
    forEachBit(labels, [&](size_t i) {
        lab_.bounds[i] = Box3();
        if (lab_.weight[i] == 0) return;
        float lo[3] = {kInf, kInf, kInf}, hi[3] = {-kInf, -kInf, -kInf};
        for (size_t b = 0; b < bricks(); ++b) {
            if (!(mask_[b] & bit(i))) continue;
            const float* q = pbox_.data() + (b * n_ + i) * 6;
            for (int a = 0; a < 3; ++a) {
                lo[a] = std::min(lo[a], q[a]);
                hi[a] = std::max(hi[a], q[3 + a]);
            }
        }
        lab_.bounds[i].extend(Vec3(lo[0] - hh, lo[1] - hh, lo[2] - hh));
        lab_.bounds[i].extend(Vec3(hi[0] + hh, hi[1] + hh, hi[2] + hh));
    });
}

void Incremental::build(const std::vector<Site>& sites, const std::vector<Cylinder>& cylinders,
                        const std::vector<RigidTransform>& transforms) {
    const Solid& s = *c_.source;
    const size_t N = s.size(), B = bricks();
    sites_ = floatSites(sites);
    cylinders_ = cylinders;
    transforms_ = transforms;
    assignHuge(lab_.label, N, uint16_t(0));
    assignHuge(lab_.dense, s.lattice.count(), uint16_t(0));
    lab_.weight.assign(n_, 0);
    lab_.bounds.assign(n_, Box3());
    bl_.resize(N);  // each written below
    mask_.assign(B, 0);
    maxd_.assign(B, 0.0f);
    pbox_.assign(B * n_ * 6, 0.0f);
    // Each brick against the sites that can be nearest to it (as relabel does), with the
    // labels' weights summed per task (integers: the same on any thread count).
    using Weights = std::array<uint64_t, 64>;
    const Weights weight = tbb::parallel_reduce(
        tbb::blocked_range<size_t>(0, B, 8), Weights{},
        [&](const tbb::blocked_range<size_t>& r, Weights acc) {
            uint32_t lab[kBrickVoxels];
            float best[kBrickVoxels];
            for (size_t b = r.begin(); b != r.end(); ++b) {
                const uint32_t p0 = start_[b], m = start_[b + 1] - p0;
                labelBrick(b, sites_, best, lab);
                for (uint32_t k = 0; k < m; ++k) {
                    const uint16_t to = uint16_t(lab[k]);
                    bl_[p0 + k] = to;
                    lab_.label[bv_[p0 + k]] = to;
                    lab_.dense[bidx_[p0 + k]] = uint16_t(to + 1);
                    acc[to] += bw_[p0 + k];
                }
                brickSummary(b, best);
            }
            return acc;
        },
        [&](Weights a, const Weights& b) {
            for (size_t i = 0; i < n_; ++i) a[i] += b[i];
            return a;
        });
    for (size_t i = 0; i < n_; ++i) lab_.weight[i] = weight[i];
    const uint64_t all = n_ == 64 ? ~uint64_t(0) : bit(n_) - 1;
    updateBounds(all);
    if (c_.cylinders || c_.transforms) {
        inCyl_.assign(n_, 0);
        inTarget_.assign(n_, 0);
        pair_.assign(n_ * n_, 0);
        active_.assign(n_ * n_, 0);
        updateSums(all, {});  // every part changed: every part and every overlapping pair summed
    }
    if (c_.surfaces) {
        surf_.resize(N);  // each written below
        const VoxelLattice& l = s.lattice;
        const long long off[6] = {1, -1, l.nx, -(long long)l.nx, (long long)l.nx * l.ny, -(long long)l.nx * l.ny};
        const uint16_t* dense = lab_.dense.data();
        tbb::parallel_for(tbb::blocked_range<size_t>(0, N, 1 << 14), [&](const tbb::blocked_range<size_t>& r) {
            for (size_t p = r.begin(); p != r.end(); ++p) surf_[p] = surfaceFlag(dense + bidx_[p], off);
        });
        clouds_.assign(n_, PartCloud());
        spare_.assign(n_, PartCloud());
        h_.assign(n_ * (n_ - 1) / 2, -1.0);
        std::vector<std::vector<uint32_t>> dirty(n_);
        for (size_t b = 0; b < B; ++b) forEachBit(mask_[b], [&](size_t i) { dirty[i].push_back(uint32_t(b)); });
        updateClouds(all, dirty);
        witness_.assign(n_ * (n_ - 1), -1);
        updateDistances(all);
    }
    built_ = true;
}

void Incremental::update(const std::vector<Site>& sites, const std::vector<Cylinder>& cylinders,
                         const std::vector<RigidTransform>& transforms) {
    if (sites.size() != n_) throw std::invalid_argument("Incremental: one site per part");
    for (const Site& st : sites)
        if (!(st.a == st.b)) throw std::invalid_argument("Incremental: point sites only");
    if (c_.cylinders && cylinders.size() != n_) throw std::invalid_argument("Incremental: one cylinder per part");
    if ((c_.transforms || c_.surfaces) && transforms.size() != n_)
        throw std::invalid_argument("Incremental: one transform per part");
    probes_ = 0;
    if (!built_) {
        build(sites, cylinders, transforms);
        lastBricks_ = bricks();
        lastRelabelled_ = c_.source->size();
        return;
    }
    rollback();
    if (c_.surfaces)
        for (size_t i = 0; i < n_; ++i) compactCloud(i);
    Journal& j = *j_;
    tbb::parallel_for(tbb::blocked_range<size_t>(0, j.changes.size(), 1 << 14), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t k = r.begin(); k != r.end(); ++k) old_[j.changes[k].p] = 0;  // the last update's marks
    });
    j.pending = true;
    j.bricks.clear();
    j.changes.clear();
    j.maxd = maxd_;
    j.changed.clear();
    j.surf.clear();
    for (auto& c : j.clouds) c.saved = false;
    j.weight = lab_.weight;
    j.bounds = lab_.bounds;
    j.sites = sites_;
    j.cylinders = cylinders_;
    j.transforms = transforms_;
    j.inCyl = inCyl_;
    j.inTarget = inTarget_;
    j.pair = pair_;
    j.active = active_;
    j.h = h_;
    j.witness = witness_;

    const FloatSites fs = floatSites(sites);
    uint64_t movedSites = 0, movedTransforms = 0, changed = 0;
    for (size_t i = 0; i < n_; ++i) {
        if (!sameSite(fs, i, sites_)) movedSites |= bit(i);
        if (!transforms.empty() && !sameTransform(transforms[i], transforms_[i])) movedTransforms |= bit(i);
        if (c_.cylinders && !sameCylinder(cylinders[i], cylinders_[i])) changed |= bit(i);
    }
    changed |= movedSites | movedTransforms;
    sites_ = fs;
    cylinders_ = cylinders;
    transforms_ = transforms;
    std::vector<Relabel>& changes = j.changes;  // also the undo record
    relabel(fs, movedSites, changes);
    lastRelabelled_ = changes.size();
    // The sums and the surfaces read the labels and write apart: side by side.
    tbb::parallel_invoke([&] { updateSums(changed, changes); }, [&] { updateSurfaces(movedTransforms, changes); });
}

Labeling Incremental::takeLabeling(const std::vector<Site>& sites) && {
    rollback();
    const FloatSites fs = floatSites(sites);
    bool same = built_ && sites.size() == n_;
    for (size_t i = 0; same && i < n_; ++i) same = sameSite(fs, i, sites_);
    Labeling out = std::move(lab_);
    built_ = false;
    if (!same) labelVoronoi(*c_.source, sites, out);
    return out;
}

void Incremental::accept() {
    Journal& j = *j_;
    j.pending = false;
}

void Incremental::rollback() {
    Journal& j = *j_;
    if (!j.pending) return;
    for (size_t i = 0; i < j.clouds.size(); ++i) {
        Journal::CloudUndo& u = j.clouds[i];
        if (!u.saved) continue;
        PartCloud& c = clouds_[i];
        if (u.whole) {  // moved: the old cloud is the spare
            const size_t before = spare_[i].begin.size();
            for (size_t k = before; k < c.begin.size(); ++k) cellOf_[size_t(c.brick[k]) * n_ + i] = -1;
            std::swap(c, spare_[i]);
            u.saved = false;
            continue;
        }
        for (auto it = u.cells_.rbegin(); it != u.cells_.rend(); ++it) {
            c.begin[it->cell] = it->begin;
            c.end[it->cell] = it->end;
            c.lox[it->cell] = it->box[0];
            c.loy[it->cell] = it->box[1];
            c.loz[it->cell] = it->box[2];
            c.hix[it->cell] = it->box[3];
            c.hiy[it->cell] = it->box[4];
            c.hiz[it->cell] = it->box[5];
        }
        for (size_t k = u.cells; k < c.begin.size(); ++k) cellOf_[size_t(c.brick[k]) * n_ + i] = -1;
        for (auto* v : {&c.begin, &c.end, &c.brick}) v->resize(u.cells);
        for (auto* v : {&c.lox, &c.loy, &c.loz, &c.hix, &c.hiy, &c.hiz}) v->resize(u.cells);
        for (auto* v : {&c.x, &c.y, &c.z}) v->resize(u.pool);
        c.src.resize(u.pool);
        c.sx = std::move(u.sx);
        c.sy = std::move(u.sy);
        c.sz = std::move(u.sz);
        c.seedAt = std::move(u.seedAt);
        c.live = u.live;
        u.saved = false;
    }
    h_ = j.h;
    witness_.swap(j.witness);
    for (auto it = j.surf.rbegin(); it != j.surf.rend(); ++it) surf_[it->first] = it->second;
    inCyl_ = j.inCyl;
    inTarget_ = j.inTarget;
    pair_ = j.pair;
    active_ = j.active;
    for (const Relabel& c : j.changes) {
        bl_[c.p] = c.from;
        lab_.label[c.v] = c.from;
        lab_.dense[bidx_[c.p]] = uint16_t(c.from + 1);
    }
    maxd_.swap(j.maxd);
    for (uint32_t t : j.changed) {
        const size_t b = j.bricks[t];
        mask_[b] = j.mask[t];
        std::copy(j.pbox.begin() + long(t * n_ * 6), j.pbox.begin() + long((t + 1) * n_ * 6), pbox_.begin() + long(b * n_ * 6));
    }
    lab_.weight = j.weight;
    lab_.bounds = j.bounds;
    sites_ = j.sites;
    cylinders_ = j.cylinders;
    transforms_ = j.transforms;
    j.pending = false;
}

// Re-labels the bricks where an owner can change: those holding a moved site's voxels, and
// those some moved site's new position may come closer to than the brick's largest distance,
// unless the brick's corners all lie on each present owner's side of the bisector.
void Incremental::relabel(const FloatSites& fs, uint64_t moved, std::vector<Relabel>& changes) {
    const size_t B = bricks();
    std::vector<size_t> movedList;
    forEachBit(moved, [&](size_t i) { movedList.push_back(i); });
    if (movedList.empty()) {
        lastBricks_ = 0;
        return;
    }
    Journal& j = *j_;
    std::vector<char> redo(B, 0);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, B, 64), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t b = r.begin(); b != r.end(); ++b) {
            const uint64_t mine = mask_[b];
            if ((mine & moved) && !(mine & (mine - 1))) {
                // One label, whose site moved: its labels stay when every other site lies
                // farther from each voxel than the moved one. Then only the largest owner
                // distance changes, and a bound serves for it (the farthest corner's).
                const size_t own = size_t(__builtin_ctzll(mine));
                bool stays = true;
                for (size_t m = 0; stays && m < n_; ++m)
                    if (m != own) stays = fartherEverywhere(b, fs, m, own);
                if (stays) {
                    maxd_[b] = farthestCorner2(&blo_[3 * b], &bhi_[3 * b], fs.ax[own], fs.ay[own], fs.az[own]);
                    redo[b] = 0;
                    continue;
                }
            }
            bool again = (mine & moved) != 0;
            for (size_t k = 0; !again && k < movedList.size(); ++k) {
                const size_t m = movedList[k];
                if (boxDistance2(&blo_[3 * b], &bhi_[3 * b], fs.ax[m], fs.ay[m], fs.az[m]) > maxd_[b]) continue;
                forEachBit(mask_[b], [&](size_t own) { again = again || !fartherEverywhere(b, fs, m, own); });
            }
            redo[b] = again;
        }
    });
    for (size_t b = 0; b < B; ++b)
        if (redo[b]) j.bricks.push_back(uint32_t(b));
    lastBricks_ = j.bricks.size();
    // Each brick's changed voxels (into its slot's stretch of kBrickVoxels in found_, so
    // nothing is allocated per move), their old labels marked, the changed bricks' boxes
    // kept (slot t of the journal's), and per task the weights moved between labels
    // (integers: the same sums on any thread count).
    struct Moved {
        std::array<int64_t, 64> weight{};
        uint64_t touched = 0;
    };
    const size_t R = j.bricks.size();
    if (found_.size() < R * kBrickVoxels) {  // grown, never shrunk: no copy of the scratch
        found_ = RawVector<Relabel>();
        found_.resize(std::min(2 * R, bricks()) * kBrickVoxels);  // R <= bricks()
    }
    foundCount_.resize(R);
    j.pbox.resize(R * n_ * 6);
    j.mask.resize(R);
    const Moved moves = tbb::parallel_reduce(
        tbb::blocked_range<size_t>(0, R, 4), Moved{},
        [&](const tbb::blocked_range<size_t>& r, Moved acc) {
            uint32_t lab[kBrickVoxels];
            float best[kBrickVoxels];
            for (size_t t = r.begin(); t != r.end(); ++t) {
                const size_t b = j.bricks[t];
                const uint32_t p0 = start_[b], m = start_[b + 1] - p0;
                labelBrick(b, fs, best, lab);
                Relabel* out = found_.data() + t * kBrickVoxels;
                uint32_t count = 0;
                for (uint32_t k = 0; k < m; ++k) {
                    const uint16_t from = bl_[p0 + k], to = uint16_t(lab[k]);
                    if (to == from) continue;
                    const uint32_t v = bv_[p0 + k];
                    out[count++] = Relabel{v, p0 + k, from, to};
                    bl_[p0 + k] = to;
                    lab_.label[v] = to;
                    lab_.dense[bidx_[p0 + k]] = uint16_t(to + 1);
                    old_[p0 + k] = uint16_t(from + 1);
                    acc.weight[from] -= int64_t(bw_[p0 + k]);
                    acc.weight[to] += int64_t(bw_[p0 + k]);
                    acc.touched |= bit(from) | bit(to);
                }
                foundCount_[t] = count;
                if (count == 0) {  // labels as they were: only the distances changed
                    float d = 0.0f;
                    for (uint32_t k = 0; k < m; ++k) d = std::max(d, best[k]);
                    maxd_[b] = d;
                    continue;
                }
                std::copy(pbox_.begin() + long(b * n_ * 6), pbox_.begin() + long((b + 1) * n_ * 6), j.pbox.begin() + long(t * n_ * 6));
                j.mask[t] = mask_[b];
                brickSummary(b, best);
            }
            return acc;
        },
        [&](Moved a, const Moved& b) {
            for (size_t i = 0; i < n_; ++i) a.weight[i] += b.weight[i];
            a.touched |= b.touched;
            return a;
        });
    size_t total = 0;
    for (size_t t = 0; t < R; ++t) total += foundCount_[t];
    changes.resize(total);
    changedStart_.clear();
    for (size_t t = 0, at = 0; t < R; ++t) {
        if (!foundCount_[t]) continue;
        j.changed.push_back(uint32_t(t));  // the slot of the kept boxes; the brick is j.bricks[t]
        changedStart_.push_back(uint32_t(at));
        at += foundCount_[t];
    }
    changedStart_.push_back(uint32_t(total));
    tbb::parallel_for(tbb::blocked_range<size_t>(0, j.changed.size(), 64), [&](const tbb::blocked_range<size_t>& r) {
        for (size_t c = r.begin(); c != r.end(); ++c) {
            const Relabel* from = found_.data() + size_t(j.changed[c]) * kBrickVoxels;
            std::copy(from, from + (changedStart_[c + 1] - changedStart_[c]), changes.begin() + long(changedStart_[c]));
        }
    });
    for (size_t i = 0; i < n_; ++i) lab_.weight[i] = uint64_t(int64_t(lab_.weight[i]) + moves.weight[i]);
    const uint64_t touched = moves.touched;
    updateBounds(touched);
}

// Whether every voxel of brick b lies farther (in float, as nearestSites computes it) from
// site m than from site `own`: d2(v, m) - d2(v, own) is linear in v, so its least value on
// the brick's box is at a corner; a margin covers float rounding (a few ulps of d2).
bool Incremental::fartherEverywhere(size_t b, const FloatSites& fs, size_t m, size_t own) const {
    const double mx = fs.ax[m], my = fs.ay[m], mz = fs.az[m], ox = fs.ax[own], oy = fs.ay[own], oz = fs.az[own];
    double least = std::numeric_limits<double>::infinity(), largest = 0.0;
    for (int c = 0; c < 8; ++c) {
        const double x = c & 1 ? bhi_[3 * b] : blo_[3 * b], y = c & 2 ? bhi_[3 * b + 1] : blo_[3 * b + 1],
                     z = c & 4 ? bhi_[3 * b + 2] : blo_[3 * b + 2];
        const double dm = (x - mx) * (x - mx) + (y - my) * (y - my) + (z - mz) * (z - mz);
        const double d0 = (x - ox) * (x - ox) + (y - oy) * (y - oy) + (z - oz) * (z - oz);
        least = std::min(least, dm - d0);
        largest = std::max(largest, std::max(dm, d0));
    }
    return least > 1e-5 * largest;
}

// The sites that can be nearest to some voxel of brick b, in order, with their indices: the
// others lie farther (in float, as nearestSites computes it) from every voxel of the box
// than its farthest corner from one of these, so they can neither win nor tie.
void Incremental::nearestOf(size_t b, const FloatSites& fs, FloatSites& near, std::vector<uint32_t>& index) const {
    const float* lo = &blo_[3 * b];
    const float* hi = &bhi_[3 * b];
    float reach = kInf;
    for (size_t i = 0; i < fs.size(); ++i) {
        const float dx = std::max(std::abs(lo[0] - fs.ax[i]), std::abs(hi[0] - fs.ax[i]));
        const float dy = std::max(std::abs(lo[1] - fs.ay[i]), std::abs(hi[1] - fs.ay[i]));
        const float dz = std::max(std::abs(lo[2] - fs.az[i]), std::abs(hi[2] - fs.az[i]));
        reach = std::min(reach, dx * dx + dy * dy + dz * dz);
    }
    for (auto* v : {&near.ax, &near.ay, &near.az, &near.dx, &near.dy, &near.dz, &near.inv}) v->clear();
    index.clear();
    for (size_t i = 0; i < fs.size(); ++i) {
        if (boxDistance2(lo, hi, fs.ax[i], fs.ay[i], fs.az[i]) > reach) continue;
        near.ax.push_back(fs.ax[i]);
        near.ay.push_back(fs.ay[i]);
        near.az.push_back(fs.az[i]);
        near.dx.push_back(0.0f);
        near.dy.push_back(0.0f);
        near.dz.push_back(0.0f);
        near.inv.push_back(0.0f);
        index.push_back(uint32_t(i));
    }
}

void Incremental::labelBrick(size_t b, const FloatSites& fs, float* best, uint32_t* lab) const {
    static thread_local FloatSites near;
    static thread_local std::vector<uint32_t> index;
    const uint32_t p0 = start_[b], m = start_[b + 1] - p0;
    nearestOf(b, fs, near, index);
    nearestSites(bx_.data() + p0, by_.data() + p0, bz_.data() + p0, m, near, best, lab);
    for (uint32_t k = 0; k < m; ++k) lab[k] = index[lab[k]];
}

uint16_t Incremental::oldLabel(uint32_t p) const { return old_[p] ? uint16_t(old_[p] - 1) : bl_[p]; }

size_t Incremental::brickOf(uint32_t p) const {
    return size_t(std::upper_bound(start_.begin(), start_.end(), p) - start_.begin()) - 1;
}

void Incremental::updateSums(uint64_t changed, const std::vector<Relabel>& changes) {
    if (!c_.cylinders && !c_.transforms) return;
    std::vector<char> part(n_, 0), pair(n_ * n_, 0), delta(n_ * n_, 0);
    for (size_t i = 0; i < n_; ++i) part[i] = (changed & bit(i)) != 0;
    if (c_.transforms) {
        std::vector<Box3> moved(n_);
        for (size_t i = 0; i < n_; ++i) moved[i] = transformedBox(lab_.bounds[i], transforms_[i]);
        for (size_t i = 0; i < n_; ++i)
            for (size_t j = i + 1; j < n_; ++j) {
                const size_t k = i * n_ + j;
                const bool now = boxOverlapVolume(moved[i], moved[j]) > 0.0;
                pair[k] = now && (part[i] || part[j] || !active_[k]);
                delta[k] = now && !pair[k];
                active_[k] = now;
                if (!now) pair_[k] = 0;
            }
    }
    deltaSums(part, delta, changes);
    recomputeSums(part, pair);
}

// The sums of the flagged parts (cylinder, target) and pairs, from their voxels, as
// measureParts computes them; the others are left as they are.
void Incremental::recomputeSums(const std::vector<char>& part, const std::vector<char>& pair) {
    const Solid& s = *c_.source;
    const Labeling& lab = lab_;
    const bool target = c_.target && c_.transforms;
    std::vector<FloatCylinder> cyl(c_.cylinders ? n_ : 0);
    for (size_t i = 0; i < cyl.size(); ++i) cyl[i] = floatCylinder(cylinders_[i]);
    std::vector<LatticeMap> targetMap(target ? n_ : 0), pairMap(n_ * n_);
    std::vector<IndexBox> partBox(n_);
    std::vector<std::vector<uint16_t>> partners(n_);
    uint64_t need = 0;
    for (size_t i = 0; i < n_; ++i) {
        partBox[i] = IndexBox::of(s.lattice, lab.bounds[i]);
        if (target) targetMap[i] = LatticeMap::of(transforms_[i], c_.target->lattice);
        if (part[i]) {
            need |= bit(i);
            if (c_.cylinders) inCyl_[i] = 0;
            inTarget_[i] = 0;
        }
        for (size_t j = i + 1; j < n_; ++j)
            if (pair[i * n_ + j]) {
                partners[i].push_back(uint16_t(j));
                pairMap[i * n_ + j] = LatticeMap::of(transforms_[i].then(transforms_[j].inverse()), s.lattice);
                pair_[i * n_ + j] = 0;
                need |= bit(i);
            }
    }
    if (!need) return;
    const Sums sums = tbb::parallel_reduce(
        tbb::blocked_range<size_t>(0, bricks(), 16), Sums(n_),
        [&](const tbb::blocked_range<size_t>& r, Sums acc) {
            float GX[kBrickVoxels], GY[kBrickVoxels], GZ[kBrickVoxels];
            uint16_t GW[kBrickVoxels];
            int32_t hit[kBrickVoxels];
            uint16_t hits[64];
            for (size_t b = r.begin(); b != r.end(); ++b)
                forEachBit(mask_[b] & need, [&](size_t i) {
                    // The chunk is label i's voxels of brick b, whose box the brick keeps: the
                    // partners it may map into, before its voxels are gathered.
                    const float* q = pbox_.data() + (b * n_ + i) * 6;
                    const ChunkBox box{{q[0], q[1], q[2]}, {q[3], q[4], q[5]}};
                    size_t nh = 0;
                    for (uint16_t j : partners[i])
                        if (mayHit(pairMap[i * n_ + j], box, partBox[j])) hits[nh++] = j;
                    if (!part[i] && nh == 0) return;
                    // A brick of one label is its own chunk; otherwise label i's voxels are gathered.
                    const uint32_t p0 = start_[b], all = start_[b + 1] - p0;
                    const float *X = bx_.data() + p0, *Y = by_.data() + p0, *Z = bz_.data() + p0;
                    const uint16_t* W = bw_.data() + p0;
                    size_t m = all;
                    if (mask_[b] != bit(i)) {
                        m = 0;
                        for (uint32_t p = p0; p < p0 + all; ++p) {
                            if (bl_[p] != i) continue;
                            GX[m] = bx_[p];
                            GY[m] = by_[p];
                            GZ[m] = bz_[p];
                            GW[m] = bw_[p];
                            ++m;
                        }
                        X = GX;
                        Y = GY;
                        Z = GZ;
                        W = GW;
                    }
                    if (part[i]) {
                        if (c_.cylinders) acc.inCyl[i] += cylinderWeight(cyl[i], X, Y, Z, W, m);
                        if (target) {
                            acc.inTarget[i] += targetWeight(targetMap[i], X, Y, Z, W, m, *c_.target, hit);
                            acc.probes += m;
                        }
                    }
                    for (size_t h = 0; h < nh; ++h) {
                        const uint16_t j = hits[h];
                        acc.pair[i * n_ + j] += pairWeight(pairMap[i * n_ + j], X, Y, Z, W, m, partBox[j], s, lab, j, hit, acc.probes);
                    }
                });
            return acc;
        },
        [](Sums a, const Sums& b) {
            a.add(b);
            return a;
        });
    for (size_t i = 0; i < n_; ++i) {
        if (part[i]) {
            if (c_.cylinders) inCyl_[i] = sums.inCyl[i];
            inTarget_[i] = sums.inTarget[i];
        }
        for (size_t j = i + 1; j < n_; ++j)
            if (pair[i * n_ + j]) pair_[i * n_ + j] = sums.pair[i * n_ + j];
    }
    probes_ += sums.probes;
}

namespace {

// Calls f(X, Y, Z, W, m, first) for the given voxels (brick-order positions into the
// coordinates x, y, z and weights w) in chunks of at most 2048, their coordinates and
// weights gathered (first: the chunk's first index into `voxels`).
template <class F>
void forChunks(const float* x, const float* y, const float* z, const uint16_t* w, const std::vector<uint32_t>& voxels,
               F&& f) {
    constexpr size_t kChunkVoxels = 2048;
    float X[kChunkVoxels], Y[kChunkVoxels], Z[kChunkVoxels];
    uint16_t W[kChunkVoxels];
    for (size_t c0 = 0; c0 < voxels.size(); c0 += kChunkVoxels) {
        const size_t m = std::min(kChunkVoxels, voxels.size() - c0);
        for (size_t k = 0; k < m; ++k) {
            const uint32_t v = voxels[c0 + k];
            X[k] = x[v];
            Y[k] = y[v];
            Z[k] = z[v];
            W[k] = w[v];
        }
        f(X, Y, Z, W, m, c0);
    }
}

}  // namespace

// Over part i's unrelabelled voxels that pair (i, j)'s map takes onto one of the lattice
// voxels `targets`: the sum of min(weight, the target voxel's occupancy). The candidates
// lie within a voxel's half diagonal of the target voxel mapped back.
uint64_t Incremental::preimageSum(size_t i, size_t j, const std::vector<uint32_t>& targets) const {
    const Solid& s = *c_.source;
    const VoxelLattice& l = s.lattice;
    const RigidTransform there = transforms_[i].then(transforms_[j].inverse());
    const RigidTransform back = there.inverse();
    const LatticeMap map = LatticeMap::of(there, l);
    const IndexBox whole = IndexBox::whole(l);
    const double reach = (0.8661 + 0.01) * l.h;  // a voxel's half diagonal, and room for float rounding
    const int dim[3] = {l.nx, l.ny, l.nz};
    const double invH = 1.0 / l.h;
    // Part i's voxels map into this box (widened by a voxel): targets outside it have none.
    Box3 reachable = transformedBox(lab_.bounds[i], there);
    reachable.min -= Vec3(l.h);
    reachable.max += Vec3(l.h);
    const uint16_t want = uint16_t(i + 1);
    std::vector<uint32_t> cand, onto;
    for (uint32_t v : targets) {
        const Vec3 q(bx_[v], by_[v], bz_[v]);
        if (!reachable.contains(q)) continue;
        const size_t r = bidx_[v];
        const Vec3 p = back.apply(q);
        int lo[3], hi[3];
        for (int a = 0; a < 3; ++a) {  // reach's slack covers the product's rounding
            lo[a] = std::max(0, int(std::ceil((p[a] - reach - l.origin[a]) * invH)));
            hi[a] = std::min(dim[a] - 1, int(std::floor((p[a] + reach - l.origin[a]) * invH)));
        }
        for (int z = lo[2]; z <= hi[2]; ++z)
            for (int y = lo[1]; y <= hi[1]; ++y)
                for (int x = lo[0]; x <= hi[0]; ++x) {
                    const size_t idx = l.index(x, y, z);
                    if (lab_.dense[idx] != want) continue;
                    const Vec3 d = l.centre(x, y, z) - p;
                    if (glm::dot(d, d) > reach * reach) continue;
                    const int32_t at = positionAt(idx);
                    if (old_[size_t(at)]) continue;
                    cand.push_back(uint32_t(at));
                    onto.push_back(uint32_t(r));
                }
    }
    uint64_t sum = 0;
    int32_t hit[2048];
    forChunks(bx_.data(), by_.data(), bz_.data(), bw_.data(), cand, [&](const float* X, const float* Y, const float* Z, const uint16_t* W, size_t m, size_t c0) {
        map.voxelsIn(X, Y, Z, m, whole, l, hit);
        for (size_t k = 0; k < m; ++k)
            if (hit[k] == int32_t(onto[c0 + k])) sum += std::min<uint32_t>(W[k], s.occupancy[onto[c0 + k]]);
    });
    return sum;
}

// The sums of the parts and pairs whose geometry stayed, moved by the relabelled voxels:
// each relabelled voxel leaves its old part's sums and enters its new part's, and, as the
// voxel a partner's voxels map onto, it changes that partner's pair sum (the partner's
// voxels that map onto it are found by mapping it back). One task per part and per pair,
// in parallel; each sums in integers, so the result is the same on any thread count.
void Incremental::deltaSums(const std::vector<char>& part, const std::vector<char>& delta,
                            const std::vector<Relabel>& changes) {
    if (changes.empty()) return;
    const Solid& s = *c_.source;
    const VoxelLattice& l = s.lattice;
    const bool target = c_.target && c_.transforms;
    // Per label, the positions that left it and that entered it, in the changes' order: per
    // chunk of changes counted, then scattered, in parallel.
    std::vector<std::vector<uint32_t>> left(n_), entered(n_);
    {
        constexpr size_t kChunk = size_t(1) << 14;
        const size_t chunks = (changes.size() + kChunk - 1) / kChunk;
        std::vector<uint32_t> nl(chunks * n_, 0), ne(chunks * n_, 0);
        tbb::parallel_for(size_t(0), chunks, [&](size_t c) {
            for (size_t k = c * kChunk; k < std::min(changes.size(), (c + 1) * kChunk); ++k) {
                ++nl[c * n_ + changes[k].from];
                ++ne[c * n_ + changes[k].to];
            }
        });
        for (size_t i = 0; i < n_; ++i) {  // the counts become each chunk's offsets
            uint32_t a = 0, e = 0;
            for (size_t c = 0; c < chunks; ++c) {
                std::swap(a, nl[c * n_ + i]);
                a += nl[c * n_ + i];
                std::swap(e, ne[c * n_ + i]);
                e += ne[c * n_ + i];
            }
            left[i].resize(a);
            entered[i].resize(e);
        }
        tbb::parallel_for(size_t(0), chunks, [&](size_t c) {
            for (size_t k = c * kChunk; k < std::min(changes.size(), (c + 1) * kChunk); ++k) {
                left[changes[k].from][nl[c * n_ + changes[k].from]++] = changes[k].p;
                entered[changes[k].to][ne[c * n_ + changes[k].to]++] = changes[k].p;
            }
        });
    }
    struct Task {
        size_t i, j;  // j == n_: part i's own sums
    };
    std::vector<Task> tasks;
    for (size_t i = 0; i < n_; ++i) {
        if (!part[i] && (c_.cylinders || target) && (!left[i].empty() || !entered[i].empty())) tasks.push_back({i, n_});
        for (size_t j = i + 1; j < n_; ++j)
            if (delta[i * n_ + j] && (!left[i].empty() || !entered[i].empty() || !left[j].empty() || !entered[j].empty()))
                tasks.push_back({i, j});
    }
    std::vector<uint64_t> addCyl(tasks.size(), 0), subCyl(tasks.size(), 0), add(tasks.size(), 0), sub(tasks.size(), 0);
    tbb::parallel_for(size_t(0), tasks.size(), [&](size_t t) {
        const size_t i = tasks[t].i, j = tasks[t].j;
        int32_t hit[2048];
        if (j == n_) {
            const FloatCylinder cyl = c_.cylinders ? floatCylinder(cylinders_[i]) : FloatCylinder{};
            const LatticeMap map = target ? LatticeMap::of(transforms_[i], c_.target->lattice) : LatticeMap();
            for (int side = 0; side < 2; ++side)
                forChunks(bx_.data(), by_.data(), bz_.data(), bw_.data(), side ? entered[i] : left[i], [&](const float* X, const float* Y, const float* Z, const uint16_t* W, size_t m, size_t) {
                    if (c_.cylinders) (side ? addCyl[t] : subCyl[t]) += cylinderWeight(cyl, X, Y, Z, W, m);
                    if (target) (side ? add[t] : sub[t]) += targetWeight(map, X, Y, Z, W, m, *c_.target, hit);
                });
            return;
        }
        // As voxels of part i, mapped into part j (before the move for those that left, after
        // it for those that entered).
        // Only images inside part j's box then (before or after) can land on it.
        const LatticeMap map = LatticeMap::of(transforms_[i].then(transforms_[j].inverse()), l);
        for (int side = 0; side < 2; ++side) {
            const IndexBox into = IndexBox::of(l, side ? lab_.bounds[j] : j_->bounds[j]);
            forChunks(bx_.data(), by_.data(), bz_.data(), bw_.data(), side ? entered[i] : left[i], [&](const float* X, const float* Y, const float* Z, const uint16_t* W, size_t m, size_t) {
                map.voxelsIn(X, Y, Z, m, into, l, hit);
                uint64_t in = 0;
                for (size_t k = 0; k < m; ++k) {
                    if (hit[k] < 0) continue;
                    const int32_t pos = positionAt(size_t(hit[k]));
                    if (pos < 0) continue;
                    const uint16_t at = side ? bl_[size_t(pos)] : oldLabel(uint32_t(pos));
                    if (at == j) in += std::min<uint32_t>(W[k], s.occupancy[size_t(hit[k])]);
                }
                (side ? add[t] : sub[t]) += in;
            });
        }
        // As the voxels part i's unrelabelled voxels map onto.
        sub[t] += preimageSum(i, j, left[j]);
        add[t] += preimageSum(i, j, entered[j]);
    });
    for (size_t t = 0; t < tasks.size(); ++t) {
        const size_t i = tasks[t].i, j = tasks[t].j;
        if (j == n_) {
            if (c_.cylinders) inCyl_[i] = inCyl_[i] + addCyl[t] - subCyl[t];
            inTarget_[i] = inTarget_[i] + add[t] - sub[t];
        } else {
            pair_[i * n_ + j] = pair_[i * n_ + j] + add[t] - sub[t];
        }
    }
}

// The surface flags of the relabelled voxels and their neighbours, then the clouds of the
// parts whose surface or transform changed, and the distances of their pairs.
void Incremental::updateSurfaces(uint64_t moved, const std::vector<Relabel>& changes) {
    if (!c_.surfaces) return;
    const Solid& s = *c_.source;
    const VoxelLattice& l = s.lattice;
    const long long off[6] = {1, -1, l.nx, -(long long)l.nx, (long long)l.nx * l.ny, -(long long)l.nx * l.ny};
    if (++nearEpoch_ == 0) {
        std::fill(cellStamp_.begin(), cellStamp_.end(), 0);
        nearEpoch_ = 1;
    }
    if (++claimEpoch_ == 0) {  // a byte: wraps every 255 updates
        std::fill(nearStamp_.begin(), nearStamp_.end(), 0);
        claimEpoch_ = 1;
    }
    // Per brick with a relabelled voxel, in parallel: the flags of its relabelled voxels and
    // their neighbours inside it (a 512-bit mask of the changes, dilated by one voxel), each
    // stamped as checked, and the neighbours across its faces, kept for after. The cells
    // where a surface point left or entered are dirty: (brick, part) as b * parts + i. Then
    // the neighbours across faces not checked yet, each by the task that claims it first.
    // Each flag is read and written by one task, so the flags do not depend on the order.
    struct Found {
        std::vector<std::pair<uint32_t, uint8_t>> undo;
        std::vector<uint32_t> dirty;
    };
    const uint32_t epoch = nearEpoch_;
    const std::vector<uint32_t>& changed = j_->changed;  // the re-labelled bricks with a change, as slots of j_->bricks
    const size_t T = changed.size();
    uint8_t* claim = nearStamp_.data();
    const uint8_t mark = claimEpoch_;
    std::vector<Found> found(T);
    if (acrossScratch_.size() < 3 * changes.size()) {
        acrossScratch_ = RawVector<uint32_t>();
        acrossScratch_.resize(3 * changes.size());
    }
    std::vector<uint32_t> acrossCount(T);
    const uint16_t* dense = lab_.dense.data();
    auto surfaceAt = [&](size_t idx) { return surfaceFlag(dense + idx, off); };
    constexpr int kBlock = kBrick + 2, kBlockFrom = 48;
    const size_t nx = size_t(l.nx), nxy = size_t(l.nx) * size_t(l.ny);
    // The labels (dense) of the 10^3 voxels around the brick of first position p0: the brick
    // and one voxel beyond each face; 0 off the lattice.
    auto loadBlock = [&](uint32_t p0, uint16_t (&out)[kBlock][kBlock][kBlock]) {
        const uint32_t q0 = bloc_[p0];
        const size_t corner = bidx_[p0] - q0 % kBrick - (q0 / kBrick) % kBrick * nx - q0 / (kBrick * kBrick) * nxy;
        const int x0 = int(corner % nx), y0 = int((corner / nx) % size_t(l.ny)), z0 = int(corner / nxy);
        const bool inside = x0 >= 1 && x0 + kBrick < l.nx;
        for (int zz = 0; zz < kBlock; ++zz)
            for (int yy = 0; yy < kBlock; ++yy) {
                uint16_t* row = out[zz][yy];
                const int y = y0 - 1 + yy, z = z0 - 1 + zz;
                if (y < 0 || y >= l.ny || z < 0 || z >= l.nz) {
                    std::fill(row, row + kBlock, uint16_t(0));
                    continue;
                }
                const uint16_t* from = dense + (size_t(z) * size_t(l.ny) + size_t(y)) * nx;
                if (inside) {
                    std::memcpy(row, from + x0 - 1, sizeof(uint16_t) * kBlock);
                    continue;
                }
                for (int xx = 0; xx < kBlock; ++xx) {
                    const int x = x0 - 1 + xx;
                    row[xx] = x >= 0 && x < l.nx ? from[x] : uint16_t(0);
                }
            }
    };
    tbb::parallel_for(tbb::blocked_range<size_t>(0, T, 4), [&](const tbb::blocked_range<size_t>& r) {
        uint16_t blk[kBlock][kBlock][kBlock];
        for (size_t t = r.begin(); t != r.end(); ++t) {
            Found& f = found[t];
            const uint32_t b = j_->bricks[changed[t]];
            uint64_t mask[kBrick] = {0}, near[kBrick] = {0};  // per z: bit x + 8 y
            // A voxel lies on at most three faces of its brick: three slots per change.
            uint32_t* out = acrossScratch_.data() + 3 * size_t(changedStart_[t]);
            uint32_t na = 0;
            for (uint32_t k = changedStart_[t]; k < changedStart_[t + 1]; ++k) {
                const uint32_t p = changes[k].p, q = bloc_[p];
                const uint32_t x = q % kBrick, y = (q / kBrick) % kBrick, z = q / (kBrick * kBrick);
                mask[z] |= uint64_t(1) << (q % 64);
                const bool face[6] = {x == kBrick - 1, x == 0, y == kBrick - 1, y == 0, z == kBrick - 1, z == 0};
                for (int d = 0; d < 6; ++d)
                    if (face[d]) out[na++] = uint32_t((long long)bidx_[p] + off[d]);
            }
            acrossCount[t] = na;
            constexpr uint64_t notFirst = 0xFEFEFEFEFEFEFEFEull, notLast = 0x7F7F7F7F7F7F7F7Full;
            for (int z = 0; z < kBrick; ++z) {
                const uint64_t m = mask[z];
                near[z] = m | ((m << 1) & notFirst) | ((m >> 1) & notLast) | (m << 8) | (m >> 8) |
                          (z > 0 ? mask[z - 1] : 0) | (z + 1 < kBrick ? mask[z + 1] : 0);
            }
            // With many voxels to check, the labels of the brick and of its face neighbours
            // first come into a 10^3 block, row by row: the rows' reads are independent, so
            // their cache misses overlap instead of following one another voxel by voxel.
            int checks = 0;
            for (int z = 0; z < kBrick; ++z) checks += __builtin_popcountll(near[z]);
            const bool block = checks >= kBlockFrom;
            if (block) loadBlock(start_[b], blk);
            uint64_t parts = 0;
            for (uint32_t p = start_[b]; p < start_[b + 1]; ++p) {
                const uint32_t q = bloc_[p];
                if (!((near[q / 64] >> (q % 64)) & 1)) continue;
                claim[p] = mark;
                uint8_t now;
                if (block) {
                    const uint16_t* c = &blk[q / 64 + 1][(q / kBrick) % kBrick + 1][q % kBrick + 1];
                    now = uint8_t((c[1] != c[0]) | (c[-1] != c[0]) | (c[kBlock] != c[0]) | (c[-kBlock] != c[0]) |
                                  (c[kBlock * kBlock] != c[0]) | (c[-kBlock * kBlock] != c[0]));
                } else {
                    now = surfaceAt(bidx_[p]);
                }
                const uint8_t was = surf_[p];
                if (was != now) {
                    f.undo.emplace_back(p, was);
                    surf_[p] = now;
                }
                if (old_[p]) {
                    if (was) parts |= bit(old_[p] - 1);
                    if (now) parts |= bit(bl_[p]);
                } else if (was != now) {
                    parts |= bit(bl_[p]);
                }
            }
            forEachBit(parts, [&](size_t i) { f.dirty.push_back(b * uint32_t(n_) + uint32_t(i)); });
        }
    });
    std::vector<uint32_t> across;
    {
        size_t total = 0;
        for (size_t t = 0; t < T; ++t) total += acrossCount[t];
        across.resize(total);
        for (size_t t = 0, at = 0; t < T; at += acrossCount[t], ++t)
            std::copy_n(acrossScratch_.data() + 3 * size_t(changedStart_[t]), acrossCount[t], across.data() + at);
    }
    constexpr size_t kPer = 1024;
    std::vector<Found> more((across.size() + kPer - 1) / kPer);
    tbb::parallel_for(size_t(0), more.size(), [&](size_t t) {
        Found& f = more[t];
        for (size_t k = t * kPer; k < std::min(across.size(), (t + 1) * kPer); ++k) {
            const int32_t q = positionAt(across[k]);
            if (q < 0) continue;
            if (__atomic_load_n(claim + q, __ATOMIC_RELAXED) == mark ||
                __atomic_exchange_n(claim + q, mark, __ATOMIC_RELAXED) == mark)
                continue;
            const uint8_t w = surf_[size_t(q)], n = surfaceAt(across[k]);
            if (w == n) continue;
            f.undo.emplace_back(uint32_t(q), w);
            surf_[size_t(q)] = n;
            f.dirty.push_back(uint32_t(brickOf(uint32_t(q))) * uint32_t(n_) + bl_[size_t(q)]);
        }
    });
    found.insert(found.end(), std::make_move_iterator(more.begin()), std::make_move_iterator(more.end()));
    std::vector<std::vector<uint32_t>> dirty(n_);
    for (const Found& f : found) {
        j_->surf.insert(j_->surf.end(), f.undo.begin(), f.undo.end());
        for (uint32_t d : f.dirty) {
            if (cellStamp_[d] == epoch) continue;
            cellStamp_[d] = epoch;
            dirty[d % n_].push_back(d / uint32_t(n_));
        }
    }
    updateClouds(moved, dirty);
    uint64_t parts = moved;
    for (size_t i = 0; i < n_; ++i)
        if (!dirty[i].empty()) parts |= bit(i);
    updateDistances(parts);
}

// The distances of every pair touching one of the given parts (whose clouds changed).
void Incremental::updateDistances(uint64_t parts) {
    std::vector<std::pair<size_t, size_t>> pairs;
    std::vector<size_t> index;
    for (size_t i = 0, k = 0; i < n_; ++i)
        for (size_t jj = i + 1; jj < n_; ++jj, ++k)
            if (parts & (bit(i) | bit(jj))) {
                pairs.emplace_back(i, jj);
                index.push_back(k);
            }
    tbb::parallel_for(size_t(0), pairs.size(), [&](size_t t) { h_[index[t]] = distance(pairs[t].first, pairs[t].second, index[t]); });
}

// Rebuilds the dirty cells of every part, and every cell of the parts whose transform
// changed (journalled while an update is pending).
void Incremental::updateClouds(uint64_t moved, const std::vector<std::vector<uint32_t>>& dirty) {
    std::vector<size_t> list;
    for (size_t i = 0; i < n_; ++i)
        if ((moved & bit(i)) || !dirty[i].empty()) list.push_back(i);
    tbb::parallel_for(size_t(0), list.size(), [&](size_t t) {
        const size_t i = list[t];
        rebuildCloud(i, (moved & bit(i)) != 0, dirty[i]);
    });
}

void Incremental::rebuildCloud(size_t i, bool moved, const std::vector<uint32_t>& dirty) {
    if (moved) return moveCloud(i, dirty);
    PartCloud& c = clouds_[i];
    Journal::CloudUndo& u = j_->clouds[i];
    const bool journal = j_->pending;
    if (journal && !u.saved) {
        u.saved = true;
        u.whole = false;
        u.pool = c.x.size();
        u.cells = c.begin.size();
        u.live = c.live;
        u.sx = c.sx;
        u.sy = c.sy;
        u.sz = c.sz;
        u.seedAt = c.seedAt;
        u.cells_.clear();
    }
    const RigidTransform& T = transforms_[i];
    // The dirty bricks from their voxels (a cell made where there is none), appended.
    for (uint32_t b : dirty) {
        int32_t& k = cellOf_[size_t(b) * n_ + i];
        if (k < 0) {
            k = int32_t(c.begin.size());
            for (auto* v : {&c.begin, &c.end}) v->push_back(0);
            c.brick.push_back(b);
            for (auto* v : {&c.lox, &c.loy, &c.loz, &c.hix, &c.hiy, &c.hiz}) v->push_back(0.0f);
        } else if (journal && uint32_t(k) < u.cells) {
            u.cells_.push_back(Journal::CellUndo{uint32_t(k), c.begin[k], c.end[k], {c.lox[k], c.loy[k], c.loz[k], c.hix[k], c.hiy[k], c.hiz[k]}});
        }
        c.live -= c.end[k] - c.begin[k];
        c.begin[k] = uint32_t(c.x.size());
        scanBrick(i, b, T, c, uint32_t(k));
        c.live += c.end[k] - c.begin[k];
    }
    chooseSeeds(c);
}

// A cell being appended to a cloud: its points' box, and the cell closed at the pool's end.
struct Incremental::CellBuilder {
    PartCloud& c;
    const RigidTransform& T;
    float lo[3] = {kInf, kInf, kInf}, hi[3] = {-kInf, -kInf, -kInf};
    // The voxel at position p (coordinates x, y, z), moved by T, as the full evaluation moves it.
    void add(uint32_t p, float x, float y, float z) {
        const Vec3 q = T.apply(Vec3(x, y, z));
        const float f[3] = {float(q.x), float(q.y), float(q.z)};
        c.x.push_back(f[0]);
        c.y.push_back(f[1]);
        c.z.push_back(f[2]);
        c.src.push_back(p);
        for (int a = 0; a < 3; ++a) {
            lo[a] = std::min(lo[a], f[a]);
            hi[a] = std::max(hi[a], f[a]);
        }
    }
    void close(uint32_t k) {
        c.end[k] = uint32_t(c.x.size());
        c.lox[k] = lo[0];
        c.loy[k] = lo[1];
        c.loz[k] = lo[2];
        c.hix[k] = hi[0];
        c.hiy[k] = hi[1];
        c.hiz[k] = hi[2];
    }
};

// Appends brick b's surface voxels of part i, moved by T, to cloud c as its cell k (begin
// set by the caller): the points, the cell's end and box.
void Incremental::scanBrick(size_t i, uint32_t b, const RigidTransform& T, PartCloud& c, uint32_t k) const {
    CellBuilder cell{c, T};
    for (uint32_t p = start_[b]; p < start_[b + 1]; ++p)
        if (bl_[p] == i && surf_[p]) cell.add(p, bx_[p], by_[p], bz_[p]);
    cell.close(k);
}

// A part whose transform changed: every point moves, so its cloud is built afresh into the
// part's spare (the same cells, in order, then the new ones; no pool to compact), and the
// old one becomes the spare, which is what a rollback swaps back.
void Incremental::moveCloud(size_t i, const std::vector<uint32_t>& dirty) {
    PartCloud& c = clouds_[i];
    PartCloud& d = spare_[i];
    const RigidTransform& T = transforms_[i];
    for (auto* v : {&d.x, &d.y, &d.z, &d.lox, &d.loy, &d.loz, &d.hix, &d.hiy, &d.hiz}) v->clear();
    for (auto* v : {&d.src, &d.begin, &d.end, &d.brick}) v->clear();
    d.x.reserve(c.live + 64);
    d.y.reserve(c.live + 64);
    d.z.reserve(c.live + 64);
    d.src.reserve(c.live + 64);
    std::vector<char> again(c.begin.size(), 0);  // the dirty cells among the old ones
    std::vector<uint32_t> fresh;                 // dirty bricks without a cell yet
    for (uint32_t b : dirty) {
        const int32_t k = cellOf_[size_t(b) * n_ + i];
        if (k < 0) fresh.push_back(b);
        else again[size_t(k)] = 1;
    }
    const size_t cells = c.begin.size() + fresh.size();
    d.begin.resize(cells);
    d.end.resize(cells);
    for (auto* v : {&d.lox, &d.loy, &d.loz, &d.hix, &d.hiy, &d.hiz}) v->resize(cells);
    d.brick = c.brick;
    d.brick.insert(d.brick.end(), fresh.begin(), fresh.end());
    for (size_t k = 0; k < cells; ++k) {
        d.begin[k] = uint32_t(d.x.size());
        if (k >= c.begin.size() || again[k]) {
            scanBrick(i, d.brick[k], T, d, uint32_t(k));
            continue;
        }
        CellBuilder cell{d, T};
        for (uint32_t e = c.begin[k], end = c.end[k]; e < end; ++e) {
            const uint32_t p = c.src[e];
            cell.add(p, bx_[p], by_[p], bz_[p]);
        }
        cell.close(uint32_t(k));
    }
    for (size_t k = c.begin.size(); k < cells; ++k) cellOf_[size_t(d.brick[k]) * n_ + i] = int32_t(k);
    d.live = d.x.size();
    chooseSeeds(d);
    std::swap(c, d);
    Journal::CloudUndo& u = j_->clouds[i];
    if (j_->pending) {
        u.saved = true;
        u.whole = true;
    }
}

// Up to 32 points scattered over the cells (every point when there are at most 32), with
// their places in the pool.
void Incremental::chooseSeeds(PartCloud& c) {
    const size_t n = c.live, seeds = std::min<size_t>(n, 32);
    for (auto* v : {&c.sx, &c.sy, &c.sz}) v->resize(seeds);
    c.seedAt.resize(seeds);
    if (!seeds) return;
    std::vector<std::pair<size_t, size_t>> rank(seeds);  // (rank among the points, seed)
    size_t stride = n < 3 ? 1 : (size_t(double(n) * 0.6180339887) | 1);
    while (std::gcd(stride, n) != 1) stride += 2;
    for (size_t k = 0, at = 0; k < seeds; ++k, at = (at + stride) % n) rank[k] = {at, k};
    std::sort(rank.begin(), rank.end());
    size_t before = 0, r = 0;
    for (size_t k = 0; k < c.begin.size() && r < seeds; ++k) {
        const size_t m = c.end[k] - c.begin[k];
        for (; r < seeds && rank[r].first < before + m; ++r) {
            const size_t e = c.begin[k] + (rank[r].first - before);
            c.sx[rank[r].second] = c.x[e];
            c.sy[rank[r].second] = c.y[e];
            c.sz[rank[r].second] = c.z[e];
            c.seedAt[rank[r].second] = uint32_t(e);
        }
        before += m;
    }
}

// Packs part i's pool and drops its empty cells once the pool holds as much again as its
// cells (only with no update pending).
void Incremental::compactCloud(size_t i) {
    PartCloud& c = clouds_[i];
    if (c.x.size() <= 2 * c.live + 4096) return;
    PartCloud d;
    d.x.reserve(c.live);
    d.y.reserve(c.live);
    d.z.reserve(c.live);
    d.src.reserve(c.live);
    for (size_t k = 0; k < c.begin.size(); ++k) {
        if (c.begin[k] == c.end[k]) {
            cellOf_[size_t(c.brick[k]) * n_ + i] = -1;
            continue;
        }
        cellOf_[size_t(c.brick[k]) * n_ + i] = int32_t(d.begin.size());
        d.begin.push_back(uint32_t(d.x.size()));
        d.x.insert(d.x.end(), c.x.begin() + c.begin[k], c.x.begin() + c.end[k]);
        d.y.insert(d.y.end(), c.y.begin() + c.begin[k], c.y.begin() + c.end[k]);
        d.z.insert(d.z.end(), c.z.begin() + c.begin[k], c.z.begin() + c.end[k]);
        d.src.insert(d.src.end(), c.src.begin() + c.begin[k], c.src.begin() + c.end[k]);
        d.end.push_back(uint32_t(d.x.size()));
        d.brick.push_back(c.brick[k]);
        d.lox.push_back(c.lox[k]);
        d.loy.push_back(c.loy[k]);
        d.loz.push_back(c.loz[k]);
        d.hix.push_back(c.hix[k]);
        d.hiy.push_back(c.hiy[k]);
        d.hiz.push_back(c.hiz[k]);
    }
    d.live = c.live;
    c = std::move(d);
    chooseSeeds(c);
}

// The Hausdorff distance of parts a and b (pair k), or -1 when either is empty. The points
// that gave it last time, where still on their part's surface, are tried first.
double Incremental::distance(size_t a, size_t b, size_t k) {
    if (clouds_[a].live == 0 || clouds_[b].live == 0) return -1.0;
    CloudView va = view(a), vb = view(b);
    float first[2][3];
    const size_t part[2] = {a, b};
    CloudView* v[2] = {&va, &vb};
    for (int side = 0; side < 2; ++side) {
        const int64_t p = witness_[2 * k + size_t(side)];
        if (p < 0 || bl_[size_t(p)] != part[side] || !surf_[size_t(p)]) continue;
        const Vec3 q = transforms_[part[side]].apply(Vec3(bx_[size_t(p)], by_[size_t(p)], bz_[size_t(p)]));
        first[side][0] = float(q.x);
        first[side][1] = float(q.y);
        first[side][2] = float(q.z);
        v[side]->first = first[side];
    }
    long w[2];
    const double h = hausdorff(va, vb, &w[0], &w[1]);
    for (int side = 0; side < 2; ++side) {
        int64_t& p = witness_[2 * k + size_t(side)];
        if (w[side] == kFirstPoint) continue;
        p = w[side] >= 0 ? int64_t(clouds_[part[side]].src[size_t(w[side])]) : -1;
    }
    return h;
}

CloudView Incremental::view(size_t i) const {
    const PartCloud& c = clouds_[i];
    CloudView v;
    v.x = c.sx.data();
    v.y = c.sy.data();
    v.z = c.sz.data();
    v.seeds = c.sx.size();
    v.cx = c.x.data();
    v.cy = c.y.data();
    v.cz = c.z.data();
    v.points = c.live;
    v.begin = c.begin.data();
    v.end = c.end.data();
    v.cells = c.begin.size();
    v.lox = c.lox.data();
    v.loy = c.loy.data();
    v.loz = c.loz.data();
    v.hix = c.hix.data();
    v.hiy = c.hiy.data();
    v.hiz = c.hiz.data();
    v.seedAt = c.seedAt.data();
    return v;
}

PartFigures Incremental::figures() const {
    return exactFigures(*c_.source, lab_, c_.cylinders, inCyl_, inTarget_, pair_, probes_);
}

}  // namespace transformable::internal
