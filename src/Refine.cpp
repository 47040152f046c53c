#include "transformable/Refine.h"

#include "DistanceTransform.h"
#include "LatticeSampling.h"
#include "Mix.h"
#include "TargetField.h"

// Boost's edge iterator (boost::optional inside) trips GCC's maybe-uninitialized analysis
// where the max-flow walks the edges; the warning is Boost's, not this file's.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#endif
#include <boost/graph/adjacency_list.hpp>
#include <boost/graph/boykov_kolmogorov_max_flow.hpp>
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <deque>
#include <glm/gtc/quaternion.hpp>
#include <limits>
#include <memory>
#include <stdexcept>

namespace transformable {

void recountLabeling(const Solid& s, Labeling& lab, size_t n) {
    lab.weight.assign(n, 0);
    lab.bounds.assign(n, Box3());
    lab.dense.assign(s.lattice.count(), 0);
    const double hh = 0.5 * s.lattice.h;
    for (size_t v = 0; v < s.size(); ++v) {
        const uint16_t l = lab.label[v];
        if (l >= n) throw std::invalid_argument("recountLabeling: a label past the last part");
        lab.dense[s.voxel[v]] = uint16_t(l + 1);
        lab.weight[l] += s.weight[v];
        const Vec3 p(s.x[v], s.y[v], s.z[v]);
        lab.bounds[l].extend(p - Vec3(hh));
        lab.bounds[l].extend(p + Vec3(hh));
    }
}

std::vector<int> componentsPerPart(const Solid& s, const Labeling& lab) {
    const VoxelLattice& L = s.lattice;
    const size_t n = lab.labels();
    std::vector<int> count(n, 0);
    std::vector<char> seen(L.count(), 0);
    std::vector<size_t> stack;
    for (size_t v = 0; v < s.size(); ++v) {
        const size_t start = s.voxel[v];
        const uint16_t m = lab.dense[start];
        if (!m || seen[start]) continue;
        ++count[m - 1u];
        seen[start] = 1;
        stack.assign(1, start);
        while (!stack.empty()) {
            const size_t c = stack.back();
            stack.pop_back();
            internal::forEachFaceNeighbour(L, c, [&](size_t d) {
                if (lab.dense[d] == m && !seen[d]) {
                    seen[d] = 1;
                    stack.push_back(d);
                }
            });
        }
    }
    return count;
}

RefineResult keepLabels(const Solid& source, const Labeling& labeling) {
    RefineResult r;
    r.kept = source;
    r.labeling = labeling;
    return r;
}

namespace {

constexpr int16_t kNone = -1;     // left out (hollow)
constexpr int16_t kOrphan = -2;   // cut off from its part, waiting for a new one

// A hint to bring the cache line at p in: the second level's lookups on the target lattice
// are at random, and waiting on memory took most of their time.
inline void prefetch(const void* p) {
#if defined(__GNUC__)
    __builtin_prefetch(p);
#else
    (void)p;
#endif
}

// A zeroed array from calloc: a large one is fresh pages from the system, which stay unmapped
// until written. The overlap counts are per target voxel and part (8.3 M voxels times the
// parts for the car at 1.6), and the images touch a few of them: zeroing them all cost 0.2 s
// of the refinement in page faults (stage timers, the car at 1.6).
template <class T>
class ZeroedArray {
public:
    void assign(size_t n) {
        data_.reset(n ? static_cast<T*>(std::calloc(n, sizeof(T))) : nullptr);
        if (n && !data_) throw std::bad_alloc();
        size_ = n;
    }
    bool empty() const { return size_ == 0; }
    T& operator[](size_t k) { return data_[k]; }
    const T& operator[](size_t k) const { return data_[k]; }

private:
    struct Free {
        void operator()(T* p) const { std::free(p); }
    };
    std::unique_ptr<T[], Free> data_;
    size_t size_ = 0;
};

// The mean of a non-empty set of points.
Vec3 centreOf(const std::vector<Vec3>& points) {
    Vec3 c(0.0);
    for (const Vec3& y : points) c += y;
    return c / double(points.size());
}

// Depth of every source voxel below the surface: distance in voxels to the nearest voxel
// centre that is less than half inside.
std::vector<float> depthBelowSurface(const Solid& s) {
    const VoxelLattice& L = s.lattice;
    std::vector<float> f(L.count(), 0.0f);
    for (size_t v = 0; v < s.size(); ++v)
        if (s.weight[v] >= (kFullOccupancy + 1) / 2) f[s.voxel[v]] = internal::kFarSquared;
    internal::squaredDistanceTransform(f, L.nx, L.ny, L.nz);
    std::vector<float> depth(s.size());
    for (size_t v = 0; v < s.size(); ++v) depth[v] = std::sqrt(f[s.voxel[v]]);
    return depth;
}

// Positions origin + h m over a box, m a whole number of voxels on a grid of `stride` voxels
// (for a central part, only on the sagittal plane). Because m is whole voxels, a point's
// voxel at origin + h m is its voxel at the origin shifted by m (by m mirrored about the
// plane for a mirror partner), so searches over the grid add integers.
struct ShiftGrid {
    Vec3 origin{0.0};
    double h = 1.0;
    int stride = 1;
    int count[3] = {1, 1, 1};
    int normalAxis = -1;  // the axis the sagittal normal lies along

    ShiftGrid(const Box3& box, double voxel, int strideVoxels, const Plane& plane, bool central, bool mirrored,
              const char* what)
        : h(voxel), stride(std::max(1, strideVoxels)) {
        const Vec3 n = glm::normalize(plane.normal);
        for (int a = 0; a < 3; ++a)
            if (std::abs(std::abs(n[a]) - 1.0) < 1e-12) normalAxis = a;
        if (normalAxis < 0 && (central || mirrored))
            throw std::invalid_argument(std::string("refine: ") + what + " needs a sagittal plane normal to an axis");
        const double step = double(stride) * h;
        origin = box.min + Vec3(0.5 * step);
        for (int a = 0; a < 3; ++a) count[a] = std::max(1, int(std::ceil((box.max[a] - origin[a]) / step)));
        if (central) {
            origin = plane.project(origin);
            count[normalAxis] = 1;
        }
    }
    size_t size() const { return size_t(count[0]) * size_t(count[1]) * size_t(count[2]); }
    // The shift of position g in voxels, mirrored about the plane for a partner.
    void shift(size_t g, bool mirrored, int d[3]) const {
        d[0] = int(g % size_t(count[0])) * stride;
        d[1] = int((g / size_t(count[0])) % size_t(count[1])) * stride;
        d[2] = int(g / (size_t(count[0]) * size_t(count[1]))) * stride;
        if (mirrored) d[normalAxis] = -d[normalAxis];
    }
    Vec3 at(size_t g) const {
        int d[3];
        shift(g, false, d);
        return origin + h * Vec3(d[0], d[1], d[2]);
    }
};

struct LatticeCell {
    int i, j, k;
};

// The voxel of lattice `l` that point p falls in, unclamped.
inline LatticeCell cellOf(const VoxelLattice& l, const Vec3& p) {
    const Vec3 u = (p - l.origin) / l.h + Vec3(0.5);
    return {int(std::floor(u.x)), int(std::floor(u.y)), int(std::floor(u.z))};
}

// Values per voxel of lattice `l` laid out by the phase of x modulo `stride`: row (z, y,
// phase) holds the columns phase, phase + stride, ... side by side, so that the cells a row
// of shifted candidates reads are contiguous (read with the stride, each came from its own
// cache line: most of the global fit's time on a large target lattice). `value(index)` gives
// the value of lattice voxel `index`.
// Where voxel (x, y, z) of lattice `l` lies in that layout.
inline size_t phasedIndex(const VoxelLattice& l, int stride, size_t x, size_t y, size_t z) {
    const size_t s = size_t(stride), w = (size_t(l.nx) + s - 1) / s;
    return (z * size_t(l.ny) + y) * s * w + (x % s) * w + x / s;
}
template <class Value>
void phaseByX(const VoxelLattice& l, int stride, std::vector<float>& out, Value&& value) {
    const size_t s = size_t(stride), w = (size_t(l.nx) + s - 1) / s;
    out.resize(size_t(l.ny) * size_t(l.nz) * s * w);
    tbb::parallel_for(0, l.nz, [&](int z) {
        for (int y = 0; y < l.ny; ++y) {
            const size_t in = l.index(0, y, z);
            for (size_t x = 0; x < size_t(l.nx); ++x) out[phasedIndex(l, stride, x, size_t(y), size_t(z))] = value(in + x);
        }
    });
}

// Every candidate of a ShiftGrid search at once: for q = r * grid.size() + g, the sum over
// the sides (the part, and its partner mirrored) of `value` at the side's cells under
// rotation r shifted to position g, with `outside` for each cell off lattice `l` (`byPhase`:
// each side's values per voxel of `l`, laid out by phaseByX with the grid's stride). One
// task per rotation and row of positions along x: a cell's y/z test and row index serve the
// whole row, and each candidate adds its cells in their order. Deterministic: one score per
// candidate, whatever the threads.
inline std::vector<double> scoreShifts(const ShiftGrid& grid, const std::vector<std::vector<LatticeCell>> base[2], int sides,
                                       const VoxelLattice& l, const float* const byPhase[2], double outside) {
    const size_t P = grid.size(), R = base[0].size(), C = P * R, nx = size_t(grid.count[0]);
    const size_t rows = C / nx;
    const size_t st = size_t(grid.stride), w = (size_t(l.nx) + st - 1) / st;
    // Per side, rotation and cell, what does not depend on the row: the positions gx in [lo,
    // hi) whose x = c.i + gx sx lies on the lattice, and the first one's offset within its
    // (z, y) row of the phase layout (x keeps one phase; its column moves by one per position).
    // Worked out once here, not once per row (the divisions were most of the search's time).
    struct Span {
        int j, k;
        int lo, hi;
        long long offset;
    };
    std::vector<std::vector<Span>> spans[2];
    for (int side = 0; side < sides; ++side) {
        spans[side].resize(R);
        const int sx = side == 1 && grid.normalAxis == 0 ? -grid.stride : grid.stride;  // x step per position
        tbb::parallel_for(size_t(0), R, [&](size_t r) {
            std::vector<Span>& out = spans[side][r];
            out.reserve(base[side][r].size());
            for (const LatticeCell& c : base[side][r]) {
                const long long n = (long long)nx, step = sx > 0 ? sx : -sx;
                const long long first = sx > 0 ? c.i : (l.nx - 1) - c.i;    // how far the first x lies inside, along sx
                const long long room = sx > 0 ? (long long)l.nx - c.i : c.i + 1; // lattice columns from the first x on, along sx
                const long long lo = first < 0 ? std::min(n, (-first + step - 1) / step) : 0;
                const long long hi = room <= 0 ? 0 : std::max(lo, std::min(n, (room + step - 1) / step));
                long long offset = 0;
                if (lo < hi) {
                    const long long x0 = c.i + lo * sx, phase = x0 % (long long)st;
                    offset = phase * (long long)w + x0 / (long long)st;
                }
                out.push_back({c.j, c.k, int(lo), int(hi), offset});
            }
        });
    }
    std::vector<double> score(C, 0.0);
    tbb::parallel_for(size_t(0), rows, [&](size_t row) {
        double* acc = score.data() + row * nx;
        const size_t r = row / (P / nx), g0 = (row % (P / nx)) * nx;
        for (int side = 0; side < sides; ++side) {
            int d[3];
            grid.shift(g0, side == 1, d);                         // d[0] = 0: the row's first position
            const long long dir = side == 1 && grid.normalAxis == 0 ? -1 : 1;
            const float* vals = byPhase[side];
            const std::vector<Span>& sp = spans[side][r];
            for (size_t q = 0; q < sp.size(); ++q) {
                const Span& c = sp[q];
                // The values are far beyond the caches on a large target lattice, and each cell's
                // lie elsewhere: ask for those of the cell 16 on (measured: the search took 0.35
                // s on the car at 1.6 instead of 0.62 s).
                if (q + 16 < sp.size()) {
                    const Span& e = sp[q + 16];
                    const int py = e.j + d[1], pz = e.k + d[2];
                    if (py >= 0 && pz >= 0 && py < l.ny && pz < l.nz && e.lo < e.hi) {
                        const float* first = vals + (size_t(pz) * size_t(l.ny) + size_t(py)) * st * w + size_t(e.offset);
                        prefetch(first);
                        prefetch(first + dir * (e.hi - e.lo - 1));
                    }
                }
                const int y = c.j + d[1], z = c.k + d[2];
                if (y < 0 || z < 0 || y >= l.ny || z >= l.nz) {
                    for (size_t gx = 0; gx < nx; ++gx) acc[gx] += outside;
                    continue;
                }
                size_t gx = 0;
                for (; gx < size_t(c.lo); ++gx) acc[gx] += outside;
                if (c.lo < c.hi) {
                    const float* at = vals + (size_t(z) * size_t(l.ny) + size_t(y)) * st * w + size_t(c.offset);
                    for (; gx < size_t(c.hi); ++gx, at += dir) acc[gx] += double(*at);
                }
                for (; gx < nx; ++gx) acc[gx] += outside;
            }
        }
    });
    return score;
}

class Refiner {
public:
    Refiner(const RefineInput& in, const RefineOptions& o) : in_(in), o_(o), s_(*in.source), L_(s_.lattice) {
        overlapWeight_ = o.overlapWeight;
        n_ = in.transforms.size();
        if (n_ == 0 || n_ > 250) throw std::invalid_argument("refine: between 1 and 250 parts");
        if (in.bones.size() != n_ || in.sites.size() != n_) throw std::invalid_argument("refine: one bone and site per part");
        if (in.start->label.size() != s_.size()) throw std::invalid_argument("refine: the start labels are not of the source");
        if (o.method == RefineMethod::Expansion && o.symmetric) throw std::invalid_argument("refine: expansion steps need symmetric off");
        field_ = internal::makeTargetField(s_.lattice.h, in.target, *in.targetSkeleton, in.bones, o.capsuleRadius, o.regionThickness);
        if (o.hullCost >= 0.0) internal::addSilhouettes(field_, in.plane.normal, in.up);
        // Without a target model the capsules stand in for it, and their silhouettes are not
        // the figure's: the pixel term fits only a model's (measured: with it, the truck's
        // end pose overlapped 1.10 %, against 0.49 % without).
        pixels_ = o.hullCost >= 0.0 && o.pixelCost >= 0.0 && in.target != nullptr;
        for (uint32_t k = 0; pixels_ && k <= kSteps; ++k) saturation_.push_back(1.0 - std::exp(-double(k) / o.pixelSpread));
        if (o.globalFit && !o.globalWide && !field_.empty()) {
            targetBox_.extend(field_.grid.centre(field_.insideLo[0], field_.insideLo[1], field_.insideLo[2]));
            targetBox_.extend(field_.grid.centre(field_.insideHi[0], field_.insideHi[1], field_.insideHi[2]));
        }
        transforms_ = in.transforms;
        const std::vector<float> depth = depthBelowSurface(s_);
        const size_t V = s_.size();
        droppable_.assign(V, 0);
        if (o.hollowVoxels >= 0.0)
            for (size_t v = 0; v < V; ++v) droppable_[v] = depth[v] > o.hollowVoxels;
        index_.assign(L_.count(), -1);
        for (size_t v = 0; v < V; ++v) index_[s_.voxel[v]] = int32_t(v);
        label_.resize(V);
        for (size_t v = 0; v < V; ++v) label_[v] = int16_t(in.start->label[v]);
        sitePoints_ = in.sites;
        if (o.placeParts) placeParts();
        if (o.symmetric) setUpMirror();
        mirrorHalf();
        unaries();
        fixSites();
        occupancy_.assign(field_.grid.count() * (n_ + 1));
        if (pixels_)
            for (int a = 0; a < 2; ++a) {
                shown_[a].assign(field_.silhouette[a].size(), 0);
                shownBy_[a].assign(field_.silhouette[a].size() * n_, 0);
            }
        for (size_t v = 0; v < V; ++v) add(v, label_[v], +1);
    }

    RefineResult run() {
        RefineResult r;
        r.energyStart = energy();
        const int rounds = o_.fitTransforms ? std::max(1, o_.fitRounds) : std::max(1, o_.rounds);
        for (int round = 0; round < rounds; ++round) {
            for (int sweep = 0; sweep < o_.maxSweeps; ++sweep) {
                ++r.sweeps;
                if ((o_.method == RefineMethod::Expansion ? expansionCycle() : icmSweep()) == 0) break;
            }
            smoothLabels();
            r.reattached += connect();
            if (mirrorHalf()) r.reattached += connect();  // the mirrored half, kept in one piece
            if (o_.fitTransforms && round + 1 < rounds) fitTransforms(round == 0);
        }
        // Settling: the overlap made dear, so that no part ends inside another; every change
        // keeps each part in one piece, so nothing needs reconnecting afterwards.
        overlapWeight_ = o_.overlapWeight * o_.settleFactor;
        settle(r);
        // Separation: what the settling cannot take out of another part (kept surface, or a
        // voxel that holds its part together) the part's transform moves out, fitted again
        // with the settling's overlap weight; then the labels settle again.
        for (int k = 0; k < o_.separateRounds && o_.fitTransforms; ++k) {
            fitTransforms(false);
            settle(r);
        }
        if (o_.clearKept) r.cleared = clearKept();
        overlapWeight_ = o_.overlapWeight;
        r.transforms = transforms_;
        r.energyEnd = energy();
        for (size_t v = 0; v < s_.size(); ++v) {
            if (label_[v] != int16_t(in_.start->label[v])) ++r.changed;
            if (label_[v] == kNone) ++r.leftOut;
        }
        build(r);
        for (long long v : site_) r.siteVoxels.push_back(v < 0 ? -1 : (long long)s_.voxel[size_t(v)]);
        return r;
    }

private:
    // The settling sweeps; then what a voxel and its mirror image cannot settle together,
    // each settles alone: no part inside another matters more than the last voxels of symmetry.
    void settle(RefineResult& r) {
        for (int sweep = 0; sweep < o_.settleSweeps; ++sweep) {
            ++r.sweeps;
            if (settleSweep() == 0) break;
        }
        if (mirrorOf_.empty()) return;
        alone_ = true;
        for (int sweep = 0; sweep < o_.settleSweeps; ++sweep) {
            ++r.sweeps;
            if (settleSweep() == 0) break;
        }
        alone_ = false;
    }

    // What the settling and the separation leave inside another part is kept surface (or a
    // voxel that holds its part together): a kept-surface voxel whose image shares its target
    // voxel with another part's is left out, where its part stays in one piece. The source
    // pose loses a pinhole of its shell for each; one voxel of a pair sharing a target voxel
    // goes, the other stays (the lower index goes first, so the result is deterministic).
    size_t clearKept() {
        size_t cleared = 0;
        for (size_t v = 0; v < s_.size(); ++v) {
            if (fixed_[v] || label_[v] < 0 || others(v, size_t(label_[v])) == 0 || !removable(v)) continue;
            release(v, -1);
            assign(v, -1, kNone);
            ++cleared;
        }
        return cleared;
    }

    // (a) per voxel and part, and the target voxel its image falls in.
    void unaries() {
        const size_t V = s_.size();
        cell_.assign(V * n_, -1);
        unary_.assign(V * n_, 0.0f);
        for (int a = 0; a < 2 && pixels_; ++a) imagePixel_[a].assign(V * n_, -1);
        const VoxelLattice& G = field_.grid;
        tbb::parallel_for(size_t(0), V, [&](size_t v) {
            const Vec3 x(s_.x[v], s_.y[v], s_.z[v]);
            for (size_t i = 0; i < n_; ++i) {
                const Vec3 y = transforms_[i].apply(x);
                int ci, cj, ck;
                const long long c = internal::voxelAt(G, y.x, y.y, y.z, ci, cj, ck) ? (long long)G.index(ci, cj, ck) : -1;
                if (c >= 0) cell_[v * n_ + i] = int32_t(c);
                if (pixels_ && c >= 0) {
                    int32_t px[2];
                    field_.pixelsOf(ci, cj, ck, px);
                    for (int a = 0; a < 2; ++a) imagePixel_[a][v * n_ + i] = px[a];
                }
                unary_[v * n_ + i] = float(targetCost(c, i, true, pixels_));
            }
        });
    }

    // (a) for an image in target voxel c (-1: off the grid) of part i; `region` adds the cost
    // of landing inside the target nearer another target bone. With confineCost, landing
    // nearer another bone costs that, inside the target or out, region or not (the fits too).
    // `byPixel`: the views a voxel shows in are priced by the pixel term (pixelCost), not here.
    double targetCost(long long c, size_t i, bool region, bool byPixel = false) const {
        const bool foreign = c >= 0 && field_.region[size_t(c)] != i;
        if (o_.confineCost >= 0.0) return baseCost(c, byPixel) + (foreign ? o_.confineCost : 0.0);
        const bool inside = c >= 0 && field_.outside[size_t(c)] <= 0.0f;
        return baseCost(c, byPixel) + (region && inside && foreign ? o_.regionCost : 0.0);
    }
    // (a) without the region costs.
    double baseCost(long long c, bool byPixel) const {
        if (c < 0) {
            const VoxelLattice& G = field_.grid;
            return o_.outsideCost + o_.outsideSlope * 2.0 * double(std::max({G.nx, G.ny, G.nz}));
        }
        const float d = field_.outside[size_t(c)];
        if (d > 0.0f) {
            if (field_.missed.empty()) return o_.outsideCost + o_.outsideSlope * double(d);
            // Hidden behind the target in both principal views costs hullCost; each view it shows in, outsideCost.
            const int missed = field_.missed[size_t(c)];
            return (missed && !byPixel ? o_.outsideCost * missed : o_.hullCost) + o_.outsideSlope * double(d);
        }
        return -o_.coverReward;
    }

    // Of the voxels u with in(u), the one nearest to p among those that must be kept (on the
    // outer shell), or among all of them when none must; -1 when there are none.
    template <class In>
    long long nearestVoxel(const Vec3& p, In&& in) const {
        long long v = -1;
        for (int pass = 0; pass < 2 && v < 0; ++pass) {
            double best = std::numeric_limits<double>::infinity();
            for (size_t u = 0; u < s_.size(); ++u) {
                if (!in(u) || (pass == 0 && droppable_[u])) continue;
                const double d = glm::length(Vec3(s_.x[u], s_.y[u], s_.z[u]) - p);
                if (d < best) {
                    best = d;
                    v = (long long)u;
                }
            }
        }
        return v;
    }

    // Each part's site voxel: its start voxel nearest to the site among those that must be
    // kept (so that the part is a piece of the outer shell, not an island in a hollow), or
    // among all its voxels when it has none of those.
    void fixSites() {
        fixed_.assign(s_.size(), 0);
        site_.assign(n_, -1);
        for (size_t i = 0; i < n_; ++i) {
            const long long v = nearestVoxel(sitePoints_[i], [&](size_t u) { return label_[u] == int16_t(i); });
            if (v < 0) continue;  // an empty part stays empty
            site_[i] = v;
        }
        // A mirror partner's site is the mirror image of its partner's, where that voxel is its.
        for (size_t i = 0; i < n_ && !mirrorOf_.empty(); ++i) {
            const size_t m = size_t(mirrorLabel(int16_t(i)));
            if (m <= i || site_[i] < 0) continue;
            const int32_t u = mirrorOf_[size_t(site_[i])];
            if (u >= 0 && label_[size_t(u)] == int16_t(m)) site_[m] = u;
        }
        for (long long v : site_)
            if (v >= 0) fixed_[size_t(v)] = 1;
    }

    // The mirror of part l: its partner, itself when central (left-out stays left out).
    int16_t mirrorLabel(int16_t l) const {
        if (l < 0 || size_t(l) >= in_.mirror.size() || in_.mirror[size_t(l)] < 0) return l;
        return int16_t(in_.mirror[size_t(l)]);
    }

    // Each voxel's mirror image about the sagittal plane (mirrorOf_, -1 where the image is not
    // a voxel of the source whose image is this one again) and its side (side_: +1 the
    // figure's left, -1 the right); both left empty unless the plane lies between two rows of
    // voxel centres.
    void setUpMirror() {
        const size_t V = s_.size();
        mirrorOf_.assign(V, -1);
        side_.assign(V, 0);
        tbb::parallel_for(size_t(0), V, [&](size_t v) {
            const Vec3 x(s_.x[v], s_.y[v], s_.z[v]);
            const double d = in_.plane.signedDistance(x);
            side_[v] = int8_t(d > 0.25 * L_.h ? 1 : d < -0.25 * L_.h ? -1 : 0);
            const Vec3 y = in_.plane.mirror(x);
            const long long c = internal::voxelAt(L_, y.x, y.y, y.z);
            if (c >= 0 && glm::length(L_.centre(L_.ijk(size_t(c))[0], L_.ijk(size_t(c))[1], L_.ijk(size_t(c))[2]) - y) < 0.25 * L_.h)
                mirrorOf_[v] = index_[size_t(c)];
        });
        const std::vector<int32_t> image = mirrorOf_;
        size_t pairs = 0;
        for (size_t v = 0; v < V; ++v) {
            const int32_t u = image[v];
            if (u < 0 || image[size_t(u)] != int32_t(v) || side_[size_t(u)] != -side_[v]) mirrorOf_[v] = -1;
            pairs += mirrorOf_[v] >= 0;
        }
        // A plane through a row of voxel centres would give that row to the central parts
        // only, which takes too much from the others (measured: the car's head took the
        // whole roof, silhouette 0.555 -> 0.462); a part without a partner part has no mirror
        // image to take: then, and where nothing pairs, the labels stay free.
        bool keepFree = pairs == 0;
        for (size_t v = 0; v < V && !keepFree; ++v) keepFree = side_[v] == 0 && image[v] == int32_t(v);
        for (size_t l = 0; l < n_ && !keepFree; ++l) keepFree = l >= in_.mirror.size() || in_.mirror[l] < 0;
        if (keepFree) {
            mirrorOf_.clear();
            side_.clear();
        }
    }

    // The voxel whose decision v follows: its mirror image when v is on the right side.
    bool follows(size_t v) const { return !alone_ && !mirrorOf_.empty() && mirrorOf_[v] >= 0 && side_[v] < 0; }
    // The right side takes the mirror of the left's labels; true when a label changed.
    bool mirrorHalf() {
        if (mirrorOf_.empty()) return false;
        bool any = false;
        for (size_t v = 0; v < s_.size(); ++v) {
            if (side_[v] <= 0 || mirrorOf_[v] < 0) continue;
            const size_t u = size_t(mirrorOf_[v]);
            const int16_t l = mirrorLabel(label_[v]);
            if (label_[u] == l || (!fixed_.empty() && fixed_[u])) continue;
            if (l == kNone && !droppable_[u]) continue;  // the outer surface stays kept
            if (!occupancy_.empty()) add(u, label_[u], -1);
            label_[u] = l;
            if (!occupancy_.empty()) add(u, l, +1);
            any = true;
        }
        return any;
    }

    void add(size_t v, int16_t l, int sign) {
        if (l < 0) return;
        const int32_t c = cell_[v * n_ + size_t(l)];
        if (c < 0) return;
        uint16_t* o = &occupancy_[size_t(c) * (n_ + 1)];
        o[0] = uint16_t(int(o[0]) + sign);
        o[1 + size_t(l)] = uint16_t(int(o[1 + size_t(l)]) + sign);
        if (pixels_)
            for (int a = 0; a < 2; ++a) {
                const size_t p = size_t(imagePixel_[a][v * n_ + size_t(l)]);
                shown_[a][p] = uint32_t(int64_t(shown_[a][p]) + sign);
                shownBy_[a][p * n_ + size_t(l)] = uint32_t(int64_t(shownBy_[a][p * n_ + size_t(l)]) + sign);
            }
    }

    // The pixel term of (a): a pixel of a principal view showing k voxel images is worth
    // pixelCost S(k) outside the target's silhouette and -pixelReward S(k) inside it, with
    // S(k) = 1 - exp(-k / pixelSpread): the silhouette IoU counts pixels, not voxels.
    double pixelWorth(int a, size_t p, uint32_t k) const {
        const double s = saturation_[std::min<uint32_t>(k, kSteps)];
        return field_.silhouette[a][p] ? -o_.pixelReward * s : o_.pixelCost * s;
    }
    // What one more image in pixel p (holding k) changes.
    double pixelStep(int a, size_t p, uint32_t k) const { return pixelWorth(a, p, k + 1) - pixelWorth(a, p, k); }

    // The pixel term of v's image under part l (v itself not counted), the views summed.
    double pixelCost(size_t v, size_t l) const {
        const int32_t c = cell_[v * n_ + l];
        if (!pixels_ || c < 0) return 0.0;
        double e = 0.0;
        for (int a = 0; a < 2; ++a) {
            const size_t p = size_t(imagePixel_[a][v * n_ + l]);
            e += pixelStep(a, p, shown_[a][p]);
        }
        return e;
    }

    // For v at l with u at m: where both images show in the same pixel, the second takes the
    // next step, not the first again.
    double sharedPixels(size_t v, size_t l, size_t u, size_t m) const {
        const int32_t c = cell_[v * n_ + l], d = cell_[u * n_ + m];
        if (!pixels_ || c < 0 || d < 0) return 0.0;
        double e = 0.0;
        for (int a = 0; a < 2; ++a) {
            const size_t p = size_t(imagePixel_[a][v * n_ + l]);
            if (int32_t(p) == imagePixel_[a][u * n_ + m]) e += pixelStep(a, p, shown_[a][p] + 1) - pixelStep(a, p, shown_[a][p]);
        }
        return e;
    }

    // The pixel term's change when part i (and its partner m, when paired) moves from its
    // transform now to t (tm): all their voxels' images, against the other parts' images.
    double pixelMove(size_t i, int m, const RigidTransform& t, const RigidTransform& tm) const {
        if (!pixels_) return 0.0;
        const VoxelLattice& G = field_.grid;
        thread_local std::vector<uint32_t> mine[2];
        thread_local std::vector<uint32_t> touched[2];
        for (int a = 0; a < 2; ++a) {
            if (mine[a].size() != field_.silhouette[a].size()) mine[a].assign(field_.silhouette[a].size(), 0);
            touched[a].clear();
        }
        auto project = [&](size_t part, const RigidTransform& tr) {
            for (uint32_t v : members_[part]) {
                const Vec3 y = tr.apply(Vec3(s_.x[v], s_.y[v], s_.z[v]));
                int ci, cj, ck;
                if (!internal::voxelAt(G, y.x, y.y, y.z, ci, cj, ck)) continue;
                int32_t px[2];
                field_.pixelsOf(ci, cj, ck, px);
                for (int a = 0; a < 2; ++a) {
                    const uint32_t p = uint32_t(px[a]);
                    if (mine[a][p]++ == 0) touched[a].push_back(p);
                }
            }
        };
        project(i, t);
        if (m >= 0) project(size_t(m), tm);
        double e = 0.0;
        for (int a = 0; a < 2; ++a)
            for (uint32_t p : touched[a]) {
                const uint32_t others = shown_[a][p] - shownBy_[a][size_t(p) * n_ + i] -
                                        (m >= 0 ? shownBy_[a][size_t(p) * n_ + size_t(m)] : 0u);
                e += pixelWorth(a, p, others + mine[a][p]) - pixelWorth(a, p, others);
                mine[a][p] = 0;
            }
        return e;
    }

    // Voxel images of parts other than l in target voxel c.
    int othersAt(size_t c, size_t l) const {
        const uint16_t* o = &occupancy_[c * (n_ + 1)];
        return int(o[0]) - int(o[1 + l]);
    }
    // Voxels of other parts in the target voxel of v's image under part l (v itself removed).
    int others(size_t v, size_t l) const {
        const int32_t c = cell_[v * n_ + l];
        if (c < 0) return 0;
        return othersAt(size_t(c), l);
    }

    // f(u) for each occupied face neighbour u of voxel v.
    template <class F>
    void neighbours(size_t v, F&& f) const {
        internal::forEachFaceNeighbour(L_, s_.voxel[v], [&](size_t idx) {
            const int32_t u = index_[idx];
            if (u >= 0) f(size_t(u));
        });
    }

    double pairCost(int16_t a, int16_t b) const {
        if (a == b) return 0.0;
        if (a < 0 || b < 0) return 0.5 * o_.smoothness;
        return o_.smoothness;
    }

    // The labels of a voxel's face neighbours, in neighbours() order: looked up once for all
    // the labels a sweep weighs (they do not change while it weighs them).
    struct NeighbourLabels {
        int16_t label[6];
        int count = 0;
    };
    NeighbourLabels neighbourLabels(size_t v) const {
        NeighbourLabels nb;
        neighbours(v, [&](size_t u) { nb.label[nb.count++] = label_[u]; });
        return nb;
    }

    double local(size_t v, int16_t l, const NeighbourLabels* nb = nullptr) const {
        double e = 0.0;
        if (l >= 0) e = double(unary_[v * n_ + size_t(l)]) + overlapWeight_ * others(v, size_t(l)) + pixelCost(v, size_t(l));
        if (nb)
            for (int k = 0; k < nb->count; ++k) e += pairCost(l, nb->label[k]);
        else
            neighbours(v, [&](size_t u) { e += pairCost(l, label_[u]); });
        return e;
    }

    // The energy of v at l, with its mirror image u (when it follows v) at the mirror of l.
    // `adjacent`: u is a face neighbour of v (faceNeighbours(v, u), computed once per voxel);
    // `nbv`, `nbu`: their neighbours' labels, when looked up already.
    double localPair(size_t v, int32_t u, int16_t l, bool adjacent, const NeighbourLabels* nbv = nullptr,
                     const NeighbourLabels* nbu = nullptr) const {
        const double e = local(v, l, nbv);
        if (u < 0 || size_t(u) == v) return e;
        const int16_t m = mirrorLabel(l);
        double pair = e + local(size_t(u), m, nbu);
        if (l >= 0 && m >= 0) pair += sharedPixels(v, size_t(l), size_t(u), size_t(m));
        if (adjacent) {
            // local() priced the edge v-u twice, each time against the other's old label; it
            // is one edge between l and its mirror, and their images may share a voxel.
            pair += pairCost(l, m) - pairCost(l, label_[size_t(u)]) - pairCost(m, label_[v]);
            if (l >= 0 && m >= 0 && l != m && cell_[v * n_ + size_t(l)] >= 0 &&
                cell_[v * n_ + size_t(l)] == cell_[size_t(u) * n_ + size_t(m)])
                pair += 2.0 * overlapWeight_;
        }
        return pair;
    }

    // Whether voxels a and b lie in each other's 3x3x3 neighbourhood, and whether they share a face.
    bool withinOne(size_t a, size_t b) const {
        const auto p = L_.ijk(s_.voxel[a]), q = L_.ijk(s_.voxel[b]);
        return std::abs(p[0] - q[0]) <= 1 && std::abs(p[1] - q[1]) <= 1 && std::abs(p[2] - q[2]) <= 1;
    }
    bool faceNeighbours(size_t a, int32_t b) const {
        if (b < 0) return false;
        const auto p = L_.ijk(s_.voxel[a]), q = L_.ijk(s_.voxel[size_t(b)]);
        return std::abs(p[0] - q[0]) + std::abs(p[1] - q[1]) + std::abs(p[2] - q[2]) == 1;
    }

    // The voxel that follows v's decision (its mirror image), or -1.
    int32_t partnerOf(size_t v) const {
        if (alone_ || mirrorOf_.empty() || side_[v] <= 0) return -1;
        const int32_t u = mirrorOf_[v];
        return u >= 0 && !fixed_[size_t(u)] ? u : -1;
    }

    // Sets v to l (and its follower u to the mirror of l), keeping the overlap counts.
    void assign(size_t v, int32_t u, int16_t l) {
        label_[v] = l;
        add(v, l, +1);
        if (u >= 0 && size_t(u) != v) {
            label_[size_t(u)] = mirrorLabel(l);
            add(size_t(u), label_[size_t(u)], +1);
        }
    }
    void release(size_t v, int32_t u) {
        add(v, label_[v], -1);
        if (u >= 0 && size_t(u) != v) add(size_t(u), label_[size_t(u)], -1);
    }

    // Asks the memory for what weighing voxel w's labels reads at random: its images' overlap
    // records on the target lattice (8.3 M voxels for the car at 1.6, far beyond the caches:
    // the sweeps waited on memory most of their time).
    void prefetchImages(size_t w) const {
        for (size_t l = 0; l < n_; ++l) {
            const int32_t c = cell_[w * n_ + l];
            if (c < 0) continue;
            prefetch(&occupancy_[size_t(c) * (n_ + 1)]);
        }
    }

    size_t icmSweep() {
        size_t changed = 0;
        for (size_t v = 0; v < s_.size(); ++v) {
            if (v + 4 < s_.size()) {
                prefetchImages(v + 4);
                if (!mirrorOf_.empty() && mirrorOf_[v + 4] >= 0) prefetchImages(size_t(mirrorOf_[v + 4]));
            }
            if (fixed_[v] || follows(v)) continue;
            const int32_t u = partnerOf(v);
            const bool adjacent = faceNeighbours(v, u);
            const int16_t now = label_[v];
            release(v, u);
            const NeighbourLabels nbv = neighbourLabels(v);
            const NeighbourLabels nbu = u >= 0 ? neighbourLabels(size_t(u)) : NeighbourLabels{};
            int16_t best = now;
            double bestE = localPair(v, u, now, adjacent, &nbv, &nbu);
            auto consider = [&](int16_t l) {
                if (l == now) return;
                const double e = localPair(v, u, l, adjacent, &nbv, &nbu);
                if (e < bestE) {
                    bestE = e;
                    best = l;
                }
            };
            if (droppable_[v] && (u < 0 || droppable_[size_t(u)])) consider(kNone);
            for (size_t l = 0; l < n_; ++l) consider(int16_t(l));
            assign(v, u, best);
            if (best != now) ++changed;
        }
        return changed;
    }

    // One cycle of alpha-expansion moves: for each label (none first, where a voxel may be
    // left out), the voxels that take it are chosen at once by a minimum cut. Returns the
    // voxels that changed.
    size_t expansionCycle() {
        size_t changed = 0;
        bool droppable = false;
        for (size_t v = 0; v < s_.size() && !droppable; ++v) droppable = droppable_[v] && !fixed_[v];
        if (droppable) changed += expand(kNone);
        for (size_t l = 0; l < n_; ++l) changed += expand(int16_t(l));
        return changed;
    }

    // The local energy of v at l with the other voxels' images frozen: (a), (b) and the pixel
    // term as ICM weighs them once v is taken out of its part (counts as they stand).
    double frozen(size_t v, int16_t l) const {
        if (l < 0) return 0.0;
        const int16_t now = label_[v];
        const size_t L = size_t(l);
        double e = double(unary_[v * n_ + L]);
        const int32_t c = cell_[v * n_ + L];
        int other = others(v, L);
        // v's own image under its part now is one of "the others" when it shares the voxel.
        if (c >= 0 && now >= 0 && now != l && cell_[v * n_ + size_t(now)] == c) --other;
        e += overlapWeight_ * double(other);
        if (pixels_ && c >= 0)
            for (int a = 0; a < 2; ++a) {
                const size_t p = size_t(imagePixel_[a][v * n_ + L]);
                uint32_t shown = shown_[a][p];
                if (now >= 0 && imagePixel_[a][v * n_ + size_t(now)] == int32_t(p)) --shown;  // v's own image
                e += pixelStep(a, p, shown);
            }
        return e;
    }

    // One alpha-expansion move: each voxel keeps its label (source side) or takes alpha (sink
    // side), the binary energy of (a) to (c) with the frozen terms built as Kolmogorov and
    // Zabih 2004 do (the boundary cost is a metric on the labels, so the cut is exact).
    size_t expand(int16_t alpha) {
        using Traits = boost::adjacency_list_traits<boost::vecS, boost::vecS, boost::directedS>;
        using Graph = boost::adjacency_list<
            boost::vecS, boost::vecS, boost::directedS, boost::no_property,
            boost::property<boost::edge_capacity_t, double,
                            boost::property<boost::edge_residual_capacity_t, double,
                                            boost::property<boost::edge_reverse_t, Traits::edge_descriptor>>>>;
        const size_t V = s_.size();
        constexpr double kForbidden = 1e12;
        Graph g(V + 2);
        const size_t src = V, sink = V + 1;
        auto cap = boost::get(boost::edge_capacity, g);
        auto rev = boost::get(boost::edge_reverse, g);
        auto link = [&](size_t a, size_t b, double c) {
            const auto e = boost::add_edge(a, b, g).first, r = boost::add_edge(b, a, g).first;
            cap[e] = c;
            cap[r] = 0.0;
            rev[e] = r;
            rev[r] = e;
        };
        std::vector<double> e0(V, 0.0), e1(V, 0.0);  // each voxel's energy keeping its label, taking alpha
        for (size_t v = 0; v < V; ++v) {
            if (label_[v] == alpha) continue;  // both ends the same
            const bool allowed = !fixed_[v] && (alpha != kNone || droppable_[v]);
            e0[v] = frozen(v, label_[v]);
            e1[v] = allowed ? frozen(v, alpha) : kForbidden;
        }
        for (size_t v = 0; v < V; ++v)
            neighbours(v, [&](size_t u) {
                if (u < v) return;  // each pair once
                const int16_t fv = label_[v], fu = label_[u];
                const double A = pairCost(fv, fu), B = pairCost(fv, alpha), C = pairCost(alpha, fu), D = 0.0;
                // E = A + (C - A) x_v + (D - C) x_u + (B + C - A - D)(1 - x_v) x_u
                e1[v] += C - A;
                e1[u] += D - C;
                const double w = B + C - A - D;
                if (w > 0.0) link(v, u, w);
            });
        for (size_t v = 0; v < V; ++v) {
            const double d = e1[v] - e0[v];
            if (d > 0.0) link(src, v, d);        // paid when v takes alpha
            else if (d < 0.0) link(v, sink, -d);  // paid when v keeps its label
        }
        std::vector<boost::default_color_type> color(V + 2);
        std::vector<Traits::edge_descriptor> pred(V + 2);
        std::vector<long> dist(V + 2);
        const auto index = boost::get(boost::vertex_index, g);
        boost::boykov_kolmogorov_max_flow(g, cap, boost::get(boost::edge_residual_capacity, g), rev,
                                          boost::make_iterator_property_map(pred.begin(), index),
                                          boost::make_iterator_property_map(color.begin(), index),
                                          boost::make_iterator_property_map(dist.begin(), index), index, src, sink);
        // The source side is what the source still reaches (its tree, black): those keep their label.
        size_t changed = 0;
        const auto keep = boost::color_traits<boost::default_color_type>::black();
        for (size_t v = 0; v < V; ++v) {
            if (label_[v] == alpha || color[v] == keep || e1[v] >= kForbidden * 0.5) continue;
            add(v, label_[v], -1);
            label_[v] = alpha;
            add(v, alpha, +1);
            ++changed;
        }
        return changed;
    }

    // Whether taking voxel v out of its part keeps the part in one piece: the part's voxels
    // face-adjacent to v stay face-connected within v's 3x3x3 neighbourhood (sufficient).
    bool removable(size_t v) const {
        const int16_t l = label_[v];
        if (l < 0) return true;
        const auto c = L_.ijk(s_.voxel[v]);
        char in[27] = {0};
        auto at = [](int dx, int dy, int dz) { return (dz + 1) * 9 + (dy + 1) * 3 + (dx + 1); };
        for (int dz = -1; dz <= 1; ++dz)
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    if (!dx && !dy && !dz) continue;
                    const int i = c[0] + dx, j = c[1] + dy, k = c[2] + dz;
                    if (i < 0 || j < 0 || k < 0 || i >= L_.nx || j >= L_.ny || k >= L_.nz) continue;
                    const int32_t u = index_[L_.index(i, j, k)];
                    in[at(dx, dy, dz)] = u >= 0 && label_[size_t(u)] == l;
                }
        static const int face[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
        int start = -1, touching = 0;
        for (const auto& f : face)
            if (in[at(f[0], f[1], f[2])]) {
                ++touching;
                start = at(f[0], f[1], f[2]);
            }
        if (touching <= 1) return true;
        char seen[27] = {0};
        int stack[27], top = 0, reached = 0;
        stack[top++] = start;
        seen[start] = 1;
        while (top) {
            const int q = stack[--top];
            const int qx = q % 3 - 1, qy = (q / 3) % 3 - 1, qz = q / 9 - 1;
            if (std::abs(qx) + std::abs(qy) + std::abs(qz) == 1) ++reached;
            for (const auto& f : face) {
                const int x = qx + f[0], y = qy + f[1], z = qz + f[2];
                if (std::abs(x) > 1 || std::abs(y) > 1 || std::abs(z) > 1 || (!x && !y && !z)) continue;
                const int w = at(x, y, z);
                if (in[w] && !seen[w]) {
                    seen[w] = 1;
                    stack[top++] = w;
                }
            }
        }
        return reached == touching;
    }

    // ICM that keeps every part in one piece: a voxel may only join a part it touches, or be
    // left out where allowed, and only leave its part when that stays connected.
    size_t settleSweep() {
        size_t changed = 0;
        for (size_t v = 0; v < s_.size(); ++v) {
            if (fixed_[v] || follows(v)) continue;
            const int32_t u = partnerOf(v);
            if (u >= 0 && label_[size_t(u)] != mirrorLabel(label_[v])) {  // not (or no longer) mirrored: each alone
                changed += settleVoxel(v, -1);
                changed += settleVoxel(size_t(u), -1);
            } else {
                changed += settleVoxel(v, u);
            }
        }
        return changed;
    }


    // One step of settleSweep for v, with its mirror image u following (u < 0: none).
    size_t settleVoxel(size_t v, int32_t u) {
        const int16_t now = label_[v];
        const bool inTheWay = now < 0 || others(v, size_t(now)) > 0 ||
                              (u >= 0 && label_[size_t(u)] >= 0 && others(size_t(u), size_t(label_[size_t(u)])) > 0);
        if (!inTheWay) return 0;  // only voxels in another part's way, or left out
        if (!removable(v) || (u >= 0 && !removable(size_t(u)))) return 0;
        // With the plane on voxel faces, v and u can be neighbours: then neither may keep the
        // other's part in one piece, nor give the other the part it joins.
        const bool near = u >= 0 && withinOne(v, size_t(u));
        if (near && label_[v] >= 0 && label_[v] == label_[size_t(u)]) return 0;
        auto touches = [&](size_t w, int16_t l, size_t except) {
            bool t = false;
            neighbours(w, [&](size_t x) { t = t || (x != except && label_[x] == l); });
            return t;
        };
        const bool adjacent = faceNeighbours(v, u);
        release(v, u);
        int16_t best = now;
        double bestE = localPair(v, u, now, adjacent);
        auto consider = [&](int16_t l) {
            if (l == now) return;
            if (u >= 0 && l >= 0 && !touches(size_t(u), mirrorLabel(l), v)) return;  // u joins only a part it touches
            if (near && l >= 0 && !touches(v, l, size_t(u))) return;                  // ... and so does v, not through u
            const double e = localPair(v, u, l, adjacent);
            if (e < bestE) {
                bestE = e;
                best = l;
            }
        };
        if (droppable_[v] && (u < 0 || droppable_[size_t(u)])) consider(kNone);
        neighbours(v, [&](size_t w) {
            if (label_[w] >= 0) consider(label_[w]);
        });
        assign(v, u, best);
        return best != now ? 1 : 0;
    }

    // A majority filter over each kept voxel's 3x3x3 neighbourhood (kept voxels only),
    // twice, all voxels at once: it removes the one-voxel slivers and notches that ICM leaves
    // and that would mesh as zero-thickness walls.
    void smoothLabels() {
        const size_t V = s_.size();
        for (int pass = 0; pass < o_.majorityPasses; ++pass) {
            std::vector<int16_t> next = label_;
            tbb::parallel_for(size_t(0), V, [&](size_t v) {
                if (fixed_[v] || label_[v] < 0) return;
                thread_local std::vector<int> votes;
                votes.assign(n_, 0);
                const auto c = L_.ijk(s_.voxel[v]);
                for (int dz = -1; dz <= 1; ++dz)
                    for (int dy = -1; dy <= 1; ++dy)
                        for (int dx = -1; dx <= 1; ++dx) {
                            const int i = c[0] + dx, j = c[1] + dy, k = c[2] + dz;
                            if (i < 0 || j < 0 || k < 0 || i >= L_.nx || j >= L_.ny || k >= L_.nz) continue;
                            const int32_t u = index_[L_.index(i, j, k)];
                            if (u >= 0 && label_[size_t(u)] >= 0) ++votes[size_t(label_[size_t(u)])];
                        }
                int16_t best = label_[v];
                for (size_t l = 0; l < n_; ++l)
                    if (votes[l] > votes[size_t(best)]) best = int16_t(l);
                next[v] = best;
            });
            if (!mirrorOf_.empty())
                for (size_t v = 0; v < V; ++v) {
                    if (side_[v] > 0 && mirrorOf_[v] >= 0 && !fixed_[size_t(mirrorOf_[v])] && label_[v] >= 0)
                        next[size_t(mirrorOf_[v])] = mirrorLabel(next[v]);
                }
            for (size_t v = 0; v < V; ++v)
                if (next[v] != label_[v]) {
                    add(v, label_[v], -1);
                    label_[v] = next[v];
                    add(v, label_[v], +1);
                }
        }
    }

    // The energy (a), without the region cost, + (b) of part i's voxels `samples` moved by t
    // instead of its transform.
    double placementCost(size_t i, const std::vector<uint32_t>& samples, const RigidTransform& t) const {
        const VoxelLattice& G = field_.grid;
        double e = 0.0;
        for (uint32_t v : samples) {
            const Vec3 y = t.apply(Vec3(s_.x[v], s_.y[v], s_.z[v]));
            const long long c = internal::voxelAt(G, y.x, y.y, y.z);
            e += targetCost(c, i, false, pixels_);
            if (c >= 0) e += overlapWeight_ * double(othersAt(size_t(c), i));
        }
        return e;
    }

    // One part being fitted (with its mirror partner m when paired): the sagittal normal,
    // the transforms its moves start from, the mirror map, and its image's centre, which
    // moves turn about.
    struct FitPart {
        size_t i = 0;
        int m = -1;
        bool central = false, paired = false;
        Vec3 nrm{0.0}, centre{0.0};
        RigidTransform tStart, mStart, mirror;
    };

    // Coordinate descent on each part's transform (a mirrored pair together, mirrored; a
    // central part within the sagittal plane), steps halving from 4 voxels and 8 degrees.
    // `global`: the first round, which also searches globally when options ask (globalFit).
    void fitTransforms(bool global) {
        const Vec3 nrm = glm::normalize(in_.plane.normal);
        const RigidTransform mirror = mirrorMap();
        const std::vector<std::vector<uint32_t>> samples = fitSamples();
        if (pixels_) {
            members_.assign(n_, {});
            for (size_t v = 0; v < s_.size(); ++v)
                if (label_[v] >= 0) members_[size_t(label_[v])].push_back(uint32_t(v));
        }
        std::vector<char> done(n_, 0);
        for (size_t i = 0; i < n_; ++i) {
            if (done[i] || samples[i].empty()) continue;
            const int m = i < in_.mirror.size() ? in_.mirror[i] : -1;
            const bool central = m == int(i), paired = m >= 0 && !central && !samples[size_t(m)].empty();
            done[i] = 1;
            if (paired) done[size_t(m)] = 1;
            const FitPart f = fitPart(i, m, central, paired, samples[i], nrm, mirror);
            RigidTransform d;  // the move so far, in target space
            double best = moveCost(f, samples, d);
            if (o_.globalFit && global) globalFit(f, samples, d, best);
            descend(f, samples, d, best);
            transforms_[i] = f.tStart.then(d);
            if (paired) transforms_[size_t(m)] = partnerMove(f, d);
            if (o_.latticeAligned) {
                transforms_[i] = snapped(transforms_[i]);
                if (paired) transforms_[size_t(m)] = snapped(transforms_[size_t(m)]);
            }
        }
        // The images moved: new target voxels and unaries, and the counts again.
        for (size_t v = 0; v < s_.size(); ++v) add(v, label_[v], -1);
        unaries();
        for (size_t v = 0; v < s_.size(); ++v) add(v, label_[v], +1);
    }

    // The voxels each part's moves are scored on: every (count / 3000)-th of its voxels (all of
    // a part of fewer than 6000).
    std::vector<std::vector<uint32_t>> fitSamples() const {
        std::vector<std::vector<uint32_t>> samples(n_);
        std::vector<size_t> count(n_, 0);
        for (size_t v = 0; v < s_.size(); ++v)
            if (label_[v] >= 0) ++count[size_t(label_[v])];
        std::vector<size_t> seen(n_, 0);
        for (size_t v = 0; v < s_.size(); ++v) {
            if (label_[v] < 0) continue;
            const size_t i = size_t(label_[v]);
            const size_t step = std::max<size_t>(1, count[i] / 3000);
            if (seen[i]++ % step == 0) samples[i].push_back(uint32_t(v));
        }
        return samples;
    }

    // Part i set up for fitting, from its samples and its transform now.
    FitPart fitPart(size_t i, int m, bool central, bool paired, const std::vector<uint32_t>& samples, const Vec3& nrm,
                    const RigidTransform& mirror) const {
        FitPart f;
        f.i = i;
        f.m = m;
        f.central = central;
        f.paired = paired;
        f.nrm = nrm;
        f.mirror = mirror;
        // The image's centre: moves turn about it.
        Vec3 centre(0.0);
        for (uint32_t v : samples) centre += transforms_[i].apply(Vec3(s_.x[v], s_.y[v], s_.z[v]));
        centre /= double(samples.size());
        f.centre = centre;
        f.mStart = paired ? transforms_[size_t(m)] : RigidTransform{};
        f.tStart = transforms_[i];
        return f;
    }

    // The partner's transform for a move d of part i (d applied after tStart): M d M after mStart.
    RigidTransform partnerMove(const FitPart& f, const RigidTransform& d) const {
        return f.mStart.then(f.mirror.then(d).then(f.mirror));
    }

    // The cost of the move d of part i on its samples, and of its partner's mirrored move.
    // With the pixel term, the samples' cost is scaled to the part's voxels and the pixel
    // term of all of them is added.
    double moveCost(const FitPart& f, const std::vector<std::vector<uint32_t>>& samples, const RigidTransform& d) const {
        auto scale = [&](size_t part) {
            return pixels_ && !samples[part].empty() ? double(members_[part].size()) / double(samples[part].size()) : 1.0;
        };
        const RigidTransform t = f.tStart.then(d), tm = f.paired ? partnerMove(f, d) : RigidTransform{};
        double e = scale(f.i) * placementCost(f.i, samples[f.i], t);
        if (f.paired) e += scale(size_t(f.m)) * placementCost(size_t(f.m), samples[size_t(f.m)], tm);
        return e + pixelMove(f.i, f.paired ? f.m : -1, t, tm);
    }

    // A few of `all` for the global search: every (size / globalSamples)-th.
    std::vector<uint32_t> fewSamples(const std::vector<uint32_t>& all) const {
        const size_t sub = std::max<size_t>(1, all.size() / size_t(std::max(1, o_.globalSamples)));
        std::vector<uint32_t> few;
        for (size_t k = 0; k < all.size(); k += sub) few.push_back(all[k]);
        return few;
    }

    // Per target voxel, what a voxel of part k costs there now, laid out by phaseByX for a
    // shift search with `stride`. Into `c`, reused between the fits: a fresh target-sized
    // array each time cost a tenth of the refinement in zeroing and page faults (perf, the toy
    // at 128).
    void voxelCosts(size_t k, int stride, std::vector<float>& c) const {
        const VoxelLattice& G = field_.grid;
        auto cost = [&](size_t x) {
            return float(targetCost((long long)x, k, false) + overlapWeight_ * double(othersAt(x, k)));
        };
        // Where no other part's image lies the overlap adds nothing: the target term alone,
        // then the voxels of the other parts' images (one pass over the parts' voxels, not a
        // read of every voxel's counts).
        phaseByX(G, stride, c, [&](size_t x) { return float(targetCost((long long)x, k, false)); });
        for (size_t v = 0; v < s_.size(); ++v) {
            if (label_[v] < 0 || size_t(label_[v]) == k) continue;
            const int32_t x = cell_[v * n_ + size_t(label_[v])];
            if (x < 0) continue;
            const auto ijk = G.ijk(size_t(x));
            c[phasedIndex(G, stride, size_t(ijk[0]), size_t(ijk[1]), size_t(ijk[2]))] = cost(size_t(x));
        }
    }

    // The target voxel of each of the few samples (fewM: the partner's) under each rotation
    // at the grid's origin: base[side][rotation][sample].
    void shiftBase(const FitPart& f, const ShiftGrid& grid, const std::vector<glm::dmat3>& rotations,
                   const std::vector<uint32_t>& few, const std::vector<uint32_t>& fewM,
                   std::vector<std::vector<LatticeCell>> base[2]) const {
        const VoxelLattice& G = field_.grid;
        for (int side = 0; side < (f.paired ? 2 : 1); ++side) {
            const std::vector<uint32_t>& vs = side ? fewM : few;
            base[side].resize(rotations.size());
            for (size_t r = 0; r < rotations.size(); ++r) {
                RigidTransform t;
                t.rotation = rotations[r];
                t.translation = grid.origin - t.rotation * f.centre;
                const RigidTransform T = side ? partnerMove(f, t) : f.tStart.then(t);
                for (uint32_t v : vs) base[side][r].push_back(cellOf(G, T.apply(Vec3(s_.x[v], s_.y[v], s_.z[v]))));
            }
        }
    }

    // Global: every axis-aligned turn about the image's centre, to every position on a
    // coarse grid over the target's lattice, scored on a few samples; the best few then on
    // all samples. Takes the best of those into d (and its cost into best) when it beats best.
    void globalFit(const FitPart& f, const std::vector<std::vector<uint32_t>>& samples, RigidTransform& d,
                   double& best) {
        const size_t i = f.i;
        const int m = f.m;
        const bool central = f.central, paired = f.paired;
        const Vec3 nrm = f.nrm;
        const std::vector<uint32_t> few = fewSamples(samples[i]), fewM = paired ? fewSamples(samples[size_t(m)]) : std::vector<uint32_t>();
        const ShiftGrid grid(o_.globalWide ? field_.grid.bounds() : targetBox_, L_.h, o_.globalStride, in_.plane,
                             central, paired, "a global fit");
        std::vector<glm::dmat3> rotations;
        for (const glm::dmat3& R : axisTurns())
            if (!central || std::abs(glm::dot(R * nrm, nrm)) > 0.999) rotations.push_back(R);
        const size_t P = grid.size(), C = P * rotations.size();
        auto moveOf = [&](size_t q) {
            RigidTransform t;
            t.rotation = rotations[q / P];
            t.translation = grid.at(q % P) - t.rotation * f.centre;
            return t;
        };
        const VoxelLattice& G = field_.grid;
        voxelCosts(i, grid.stride, costs_[0]);
        if (paired) voxelCosts(size_t(m), grid.stride, costs_[1]);
        const double offGrid = targetCost(-1, i, false);
        std::vector<std::vector<LatticeCell>> base[2];  // [side][rotation][sample]: the voxel at the grid's origin
        shiftBase(f, grid, rotations, few, fewM, base);
        const float* const costs[2] = {costs_[0].data(), costs_[1].data()};
        const std::vector<double> score = scoreShifts(grid, base, paired ? 2 : 1, G, costs, offGrid);
        // The best few on all samples (ties to the lower index: deterministic).
        std::vector<size_t> rank(C);
        for (size_t q = 0; q < C; ++q) rank[q] = q;
        const size_t K = std::min<size_t>(C, size_t(std::max(1, o_.globalKeep)));
        std::partial_sort(rank.begin(), rank.begin() + long(K), rank.end(),
                          [&](size_t a, size_t b) { return score[a] < score[b] || (score[a] == score[b] && a < b); });
        std::vector<double> full(K);
        tbb::parallel_for(size_t(0), K, [&](size_t k) { full[k] = moveCost(f, samples, moveOf(rank[k])); });
        for (size_t k = 0; k < K; ++k)
            if (full[k] < best) {
                best = full[k];
                d = moveOf(rank[k]);
            }
    }

    // Coordinate descent from the move d (cost best): a step along or about each axis while
    // one improves, the steps halving when none does, until they are below half a voxel.
    void descend(const FitPart& f, const std::vector<std::vector<uint32_t>>& samples, RigidTransform& d, double& best) const {
        const bool central = f.central;
        const Vec3 nrm = f.nrm;
        const Vec3 centre = f.centre;
        double stepT = 4.0 * L_.h, stepR = 8.0 * std::acos(-1.0) / 180.0;
        const Vec3 axes[3] = {Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1)};
        for (int evals = 0; evals < 600 && stepT > 0.5 * L_.h;) {
            bool improved = false;
            for (int k = 0; k < 12; ++k) {
                const Vec3 axis = axes[(k / 2) % 3];
                const double sign = k % 2 ? -1.0 : 1.0;
                RigidTransform step;
                if (k < 6) {
                    Vec3 dir = axis;
                    if (central) dir -= glm::dot(dir, nrm) * nrm;  // stay in the plane
                    if (glm::length(dir) < 1e-9) continue;
                    step.translation = sign * stepT * dir;
                } else {
                    if (o_.latticeAligned) continue;  // whole voxels only: no small turns
                    const Vec3 ax = central ? nrm : axis;
                    if (central && k >= 8) continue;  // one axis only: the normal
                    const glm::dmat3 R = glm::mat3_cast(glm::angleAxis(sign * stepR, ax));
                    const Vec3 c = d.apply(centre);  // turn about the moved image's centre
                    step.rotation = R;
                    step.translation = c - R * c;
                }
                const RigidTransform trial = d.then(step);
                const double e = moveCost(f, samples, trial);
                ++evals;
                if (e < best - 1e-9) {
                    best = e;
                    d = trial;
                    improved = true;
                }
            }
            if (!improved) {
                stepT *= 0.5;
                stepR *= 0.5;
            }
        }
    }

    // With an axis-aligned turn, t moved by less than half a voxel so that the source lattice
    // maps onto the target lattice voxel for voxel (images then never share a voxel partly).
    RigidTransform snapped(const RigidTransform& t) const {
        for (int c = 0; c < 3; ++c)
            for (int r = 0; r < 3; ++r) {
                const double a = std::abs(t.rotation[c][r]);
                if (a > 1e-9 && std::abs(a - 1.0) > 1e-9) return t;
            }
        RigidTransform r = t;
        for (int c = 0; c < 3; ++c)
            for (int k = 0; k < 3; ++k) r.rotation[c][k] = std::round(t.rotation[c][k]);
        const Vec3 u = (r.rotation * L_.origin + r.translation - field_.grid.origin) / L_.h;
        r.translation += (Vec3(std::round(u.x), std::round(u.y), std::round(u.z)) - u) * L_.h;
        return r;
    }

    // The 24 turns that map the axes onto the axes.
    static std::vector<glm::dmat3> axisTurns() {
        std::vector<glm::dmat3> turns;
        for (int a = 0; a < 3; ++a)
            for (int b = 0; b < 3; ++b) {
                if (b == a) continue;
                for (int sa = -1; sa <= 1; sa += 2)
                    for (int sb = -1; sb <= 1; sb += 2) {
                        Vec3 ca(0.0), cb(0.0);
                        ca[a] = sa;
                        cb[b] = sb;
                        turns.push_back(glm::dmat3(ca, cb, glm::cross(ca, cb)));
                    }
            }
        return turns;
    }

    // The reflection about the sagittal plane, as a rigid map.
    RigidTransform mirrorMap() const {
        const Vec3 nrm = glm::normalize(in_.plane.normal);
        RigidTransform m;
        m.rotation = glm::dmat3(1.0) - 2.0 * glm::outerProduct(nrm, nrm);
        m.translation = 2.0 * glm::dot(in_.plane.point, nrm) * nrm;
        return m;
    }

    // The map T(x) = R (x - p) + c (c the centre of part i's target region) that pulls the
    // region back onto the most worth in the source: R among the axis-aligned turns (a central
    // part's keep the sagittal normal; unless latticeAligned, the part's own turn too), p on a
    // ShiftGrid over the source scored on a sample of the region, then refined by halving
    // steps down to one voxel on all of it. With a partner m (>= 0), its region pulled back by
    // M T M counts as well.
    // A variant's map for part i: one of the coarse maps scoring within placeSlack of the best,
    // drawn by a hash of (placeVariant, i, pass): the same on any thread count.
    size_t drawNearBest(const std::vector<double>& scores, size_t bestQ, size_t i, int pass) const {
        if (!(o_.placeSlack > 0.0)) return bestQ;
        const double floor = scores[bestQ] - o_.placeSlack * std::abs(scores[bestQ]);
        std::vector<size_t> near;
        for (size_t q = 0; q < scores.size(); ++q)
            if (scores[q] >= floor) near.push_back(q);
        const uint64_t z =
            internal::mix64(o_.placeVariant * internal::kGolden64 + uint64_t(i) * 0xBF58476D1CE4E5B9ull + uint64_t(pass));
        return near[size_t(z % uint64_t(near.size()))];
    }

    RigidTransform bestPlacement(size_t i, int m, bool central, int pass, const std::vector<std::vector<Vec3>>& region,
                                 const std::vector<float>& worth, const RigidTransform& M) const {
        const bool paired = m >= 0;
        const Vec3 nrm = glm::normalize(in_.plane.normal);
        Vec3 c = centreOf(region[i]);
        if (central) c = in_.plane.project(c);
        std::vector<glm::dmat3> rotations;
        for (const glm::dmat3& R : axisTurns())
            if (!central || std::abs(glm::dot(R * nrm, nrm)) > 0.999) rotations.push_back(R);
        if (!o_.latticeAligned) rotations.push_back(transforms_[i].rotation);
        // x = R^T (y - c) + p; the partner's x' = M (R^T (M y' - c) + p).
        auto mapOf = [&](const glm::dmat3& R, const Vec3& p) {
            RigidTransform t;
            t.rotation = R;
            t.translation = c - R * p;
            return t;
        };
        auto score = [&](const RigidTransform& t) {
            double e = 0.0;
            for (int side = 0; side < (paired ? 2 : 1); ++side) {
                const RigidTransform inv = (side ? M.then(t).then(M) : t).inverse();
                for (const Vec3& y : region[side ? size_t(m) : i]) {
                    const Vec3 x = inv.apply(y);
                    const long long v = internal::voxelAt(L_, x.x, x.y, x.z);
                    if (v >= 0) e += worth[size_t(v)];
                }
            }
            return e;
        };
        const size_t coarse = std::max<size_t>(1, region[i].size() / size_t(std::max(1, o_.placeSamples)));
        const ShiftGrid grid(L_.bounds(), L_.h, o_.placeStride, in_.plane, central, paired, "placing parts");
        const size_t P = grid.size();
        std::vector<std::vector<LatticeCell>> base[2];  // [side][rotation][sample]: the voxel at the grid's origin
        for (int side = 0; side < (paired ? 2 : 1); ++side) {
            const std::vector<Vec3>& ys = region[side ? size_t(m) : i];
            base[side].resize(rotations.size());
            for (size_t r = 0; r < rotations.size(); ++r) {
                const RigidTransform t = mapOf(rotations[r], grid.origin);
                const RigidTransform inv = (side ? M.then(t).then(M) : t).inverse();
                for (size_t k = 0; k < ys.size(); k += coarse) base[side][r].push_back(cellOf(L_, inv.apply(ys[k])));
            }
        }
        std::vector<float> phased;
        phaseByX(L_, grid.stride, phased, [&](size_t x) { return worth[x]; });
        const float* const worths[2] = {phased.data(), phased.data()};
        const std::vector<double> scores = scoreShifts(grid, base, paired ? 2 : 1, L_, worths, 0.0);
        size_t bestQ = size_t(std::max_element(scores.begin(), scores.end()) - scores.begin());
        if (o_.placeVariant > 0) bestQ = drawNearBest(scores, bestQ, i, pass);
        const glm::dmat3 R = rotations[bestQ / P];
        Vec3 p = grid.at(bestQ % P);
        double best = score(mapOf(R, p));
        for (double step = 0.5 * double(grid.stride) * L_.h; step >= 0.99 * L_.h; step *= 0.5) {
            for (bool improved = true; improved;) {
                improved = false;
                for (int k = 0; k < 6; ++k) {
                    Vec3 d(0.0);
                    d[k / 2] = k % 2 ? -step : step;
                    if (central) d -= glm::dot(d, nrm) * nrm;
                    if (glm::length(d) < 1e-9) continue;
                    const double e = score(mapOf(R, p + d));
                    if (e > best + 1e-9) {
                        best = e;
                        p += d;
                        improved = true;
                    }
                }
            }
        }
        return mapOf(R, p);
    }

    // A part whose placement claimed nothing would end with no voxel (its region lies where the
    // source has nothing left to give, as a chair's leg once the seat and the back have taken
    // a board too small for the figure). It claims one voxel, so that the settling grows it
    // from there like any part: the source voxel whose image lies nearest its region's centre
    // (with no region, the voxel nearest its site), unclaimed first, else one taken from a part
    // that keeps others.
    void claimForEmptyParts(std::vector<int16_t>& claim, const std::vector<std::vector<Vec3>>& region) const {
        const size_t V = s_.size();
        std::vector<size_t> claimed(n_, 0);
        for (size_t v = 0; v < V; ++v)
            if (claim[v] >= 0) ++claimed[size_t(claim[v])];
        for (size_t i = 0; i < n_; ++i) {
            if (claimed[i] > 0) continue;
            const Vec3 aim = region[i].empty() ? sitePoints_[i] : centreOf(region[i]);
            long long pick = -1;
            int pickRank = 2;
            double pickDistance = std::numeric_limits<double>::infinity();
            for (size_t v = 0; v < V; ++v) {
                const int rank = claim[v] == kNone ? 0 : claimed[size_t(claim[v])] > 1 ? 1 : 2;
                if (rank == 2) continue;
                const Vec3 x(s_.x[v], s_.y[v], s_.z[v]);
                const double d = glm::length((region[i].empty() ? x : transforms_[i].apply(x)) - aim);
                if (rank < pickRank || (rank == pickRank && d < pickDistance)) {
                    pick = (long long)v;
                    pickRank = rank;
                    pickDistance = d;
                }
            }
            if (pick < 0) continue;  // fewer voxels than parts: nothing to give
            if (claim[size_t(pick)] >= 0) --claimed[size_t(claim[size_t(pick)])];
            claim[size_t(pick)] = int16_t(i);
            ++claimed[i];
        }
    }

    // Global placement (docs/design.md decision 16): each part's target region, the target
    // voxels nearest its bone, is pulled back into the source by a rigid map chosen among the
    // 24 axis-aligned turns (and, unless latticeAligned, the part's own) and every position on a coarse grid,
    // then refined to one voxel; the map claiming the most unclaimed source (the kept shell
    // counting 1 + placeShellBonus, interior 1) wins. Parts go largest region first, a mirrored
    // pair together (the partner's map mirrored, M T M), a central part kept on the plane. The
    // claimed voxels take the part's label, the rest the label of the nearest claimed voxel;
    // ICM then settles every voxel as usual.
    void placeParts() {
        const VoxelLattice& G = field_.grid;
        const size_t V = s_.size();
        const RigidTransform M = mirrorMap();
        std::vector<std::vector<Vec3>> region(n_);
        for (size_t c = 0; c < G.count(); ++c)
            if (field_.outside[c] == 0.0f && field_.region[c] < n_) {
                const auto ijk = G.ijk(c);
                region[field_.region[c]].push_back(G.centre(ijk[0], ijk[1], ijk[2]));
            }
        // Per source lattice voxel: what claiming it is worth (0: outside or claimed).
        std::vector<float> worth(L_.count(), 0.0f);
        auto worthOf = [&](size_t v) { return droppable_[v] ? 1.0f : float(1.0 + o_.placeShellBonus); };
        for (size_t v = 0; v < V; ++v) worth[s_.voxel[v]] = worthOf(v);
        std::vector<int16_t> claim(V, kNone);
        std::vector<size_t> order(n_);
        for (size_t i = 0; i < n_; ++i) order[i] = i;
        std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return region[a].size() > region[b].size(); });
        for (int pass = 0; pass < std::max(1, o_.placePasses); ++pass) {
            std::vector<char> done(n_, 0);
            for (size_t i : order) {
                if (done[i] || region[i].empty()) continue;
                const int m = i < in_.mirror.size() ? in_.mirror[i] : -1;
                const bool central = m == int(i), paired = m >= 0 && !central && !region[size_t(m)].empty();
                done[i] = 1;
                if (paired) done[size_t(m)] = 1;
                if (pass > 0)  // placed again: its voxels (and its partner's) are free meanwhile
                    for (size_t v = 0; v < V; ++v)
                        if (claim[v] == int16_t(i) || (paired && claim[v] == int16_t(m))) {
                            claim[v] = kNone;
                            worth[s_.voxel[v]] = worthOf(v);
                        }
                transforms_[i] = bestPlacement(i, paired ? m : -1, central, pass, region, worth, M);
                if (paired) transforms_[size_t(m)] = M.then(transforms_[i]).then(M);
                if (o_.latticeAligned) {
                    transforms_[i] = snapped(transforms_[i]);
                    if (paired) transforms_[size_t(m)] = snapped(transforms_[size_t(m)]);
                }
                // Claim: the unclaimed source voxels whose images land in the part's own region.
                for (int side = 0; side < (paired ? 2 : 1); ++side) {
                    const size_t k = side ? size_t(m) : i;
                    for (size_t v = 0; v < V; ++v) {
                        if (claim[v] != kNone) continue;
                        const Vec3 y = transforms_[k].apply(Vec3(s_.x[v], s_.y[v], s_.z[v]));
                        const long long cell = internal::voxelAt(G, y.x, y.y, y.z);
                        if (cell < 0 || field_.outside[size_t(cell)] > 0.0f || field_.region[size_t(cell)] != k) continue;
                        claim[v] = int16_t(k);
                        worth[s_.voxel[v]] = 0.0f;
                    }
                }
            }
        }
        claimForEmptyParts(claim, region);
        // The labels: claimed voxels their part's; the rest the nearest claimed voxel's (breadth first).
        std::deque<size_t> queue;
        std::vector<Vec3> centre(n_, Vec3(0.0));
        std::vector<size_t> count(n_, 0);
        for (size_t v = 0; v < V; ++v)
            if (claim[v] >= 0) {
                queue.push_back(v);
                centre[size_t(claim[v])] += Vec3(s_.x[v], s_.y[v], s_.z[v]);
                ++count[size_t(claim[v])];
            }
        if (queue.empty()) return;  // nothing placed: keep the start labels
        while (!queue.empty()) {
            const size_t v = queue.front();
            queue.pop_front();
            neighbours(v, [&](size_t u) {
                if (claim[u] != kNone) return;
                claim[u] = claim[v];
                queue.push_back(u);
            });
        }
        for (size_t v = 0; v < V; ++v)
            if (claim[v] >= 0) label_[v] = claim[v];
        for (size_t i = 0; i < n_; ++i)
            if (count[i]) sitePoints_[i] = centre[i] / double(count[i]);
    }

    double energy() const {
        double e = 0.0;
        for (size_t v = 0; v < s_.size(); ++v) {
            const int16_t l = label_[v];
            if (l >= 0) e += double(unary_[v * n_ + size_t(l)]) + 0.5 * overlapWeight_ * others(v, size_t(l));
            neighbours(v, [&](size_t u) { e += 0.5 * pairCost(l, label_[u]); });
        }
        if (pixels_)
            for (int a = 0; a < 2; ++a)
                for (size_t p = 0; p < shown_[a].size(); ++p) e += pixelWorth(a, p, shown_[a][p]);
        return e;
    }

    // When the label steps have cut a part's site off from the part's largest 6-connected
    // piece, the site moves to that piece (its voxel nearest the site point, as in fixSites),
    // so that (d) keeps the piece and not the remnant around the old site: no part is lost to
    // one voxel.
    void resite() {
        const size_t V = s_.size();
        std::deque<size_t> queue;
        std::vector<int32_t> piece(V, -1);
        std::vector<size_t> pieceSize;
        for (size_t v = 0; v < V; ++v) {
            if (label_[v] < 0 || piece[v] >= 0) continue;
            const int32_t id = int32_t(pieceSize.size());
            pieceSize.push_back(0);
            piece[v] = id;
            queue.push_back(v);
            while (!queue.empty()) {
                const size_t w = queue.front();
                queue.pop_front();
                ++pieceSize.back();
                neighbours(w, [&](size_t u) {
                    if (piece[u] < 0 && label_[u] == label_[w]) {
                        piece[u] = id;
                        queue.push_back(u);
                    }
                });
            }
        }
        std::vector<int32_t> largest(n_, -1);  // per part, its largest piece (the first found of equals)
        for (size_t v = 0; v < V; ++v) {
            if (label_[v] < 0) continue;
            int32_t& b = largest[size_t(label_[v])];
            if (b < 0 || pieceSize[size_t(piece[v])] > pieceSize[size_t(b)]) b = piece[v];
        }
        for (size_t i = 0; i < n_; ++i) {
            if (site_[i] < 0 || largest[i] < 0) continue;
            const size_t at = size_t(piece[size_t(site_[i])]);
            if (pieceSize[at] >= pieceSize[size_t(largest[i])]) continue;
            const long long to = nearestVoxel(sitePoints_[i], [&](size_t v) { return piece[v] == largest[i]; });
            fixed_[size_t(site_[i])] = 0;
            site_[i] = to;
            fixed_[size_t(to)] = 1;
        }
    }

    // (d): each part keeps the 6-connected piece of its site; the rest joins a neighbouring
    // part, or is left out where allowed. Returns the voxels moved.
    size_t connect() {
        const size_t V = s_.size();
        std::vector<char> reached(V, 0);
        std::deque<size_t> queue;
        if (o_.resite && pixels_) resite();  // measured: on the capsules of a scene without a target model it moved the truck's sites and its end pose overlapped 0.88 %, against 0.49 % (docs/results.md)
        for (size_t i = 0; i < n_; ++i) {
            if (site_[i] < 0) continue;
            reached[size_t(site_[i])] = 1;
            queue.push_back(size_t(site_[i]));
            while (!queue.empty()) {
                const size_t v = queue.front();
                queue.pop_front();
                neighbours(v, [&](size_t u) {
                    if (!reached[u] && label_[u] == int16_t(i)) {
                        reached[u] = 1;
                        queue.push_back(u);
                    }
                });
            }
        }
        size_t moved = 0;
        for (size_t v = 0; v < V; ++v) {
            if (label_[v] < 0 || reached[v]) continue;
            add(v, label_[v], -1);
            label_[v] = droppable_[v] ? kNone : kOrphan;
            ++moved;
        }
        // Orphans join the part they touch first, growing out from the connected parts
        // through orphans, then (where an orphan touches none) through left-out voxels,
        // which are kept on the way.
        for (int pass = 0; pass < 2; ++pass) {
            std::vector<int32_t> parent(V, -1);
            std::vector<char> seen(V, 0);
            queue.clear();
            for (size_t v = 0; v < V; ++v)
                if (label_[v] >= 0) {
                    seen[v] = 1;
                    queue.push_back(v);
                }
            bool any = false;
            while (!queue.empty()) {
                const size_t v = queue.front();
                queue.pop_front();
                neighbours(v, [&](size_t u) {
                    if (seen[u]) return;
                    const bool through = label_[u] == kOrphan || (pass == 1 && label_[u] == kNone);
                    if (!through) return;
                    seen[u] = 1;
                    parent[u] = int32_t(v);
                    queue.push_back(u);
                    any = any || label_[u] == kOrphan;
                });
            }
            if (!any) continue;
            // Labels flow from the parents, in the order the search reached the voxels.
            std::vector<size_t> order;
            for (size_t v = 0; v < V; ++v)
                if (label_[v] == kOrphan && seen[v]) order.push_back(v);
            for (size_t v : order) {
                // Walk back to a part voxel, then label the path.
                std::vector<size_t> path;
                size_t u = v;
                while (label_[u] < 0) {
                    path.push_back(u);
                    u = size_t(parent[u]);
                }
                for (size_t w : path) {
                    label_[w] = label_[u];
                    add(w, label_[w], +1);
                }
            }
        }
        for (size_t v = 0; v < V; ++v)
            if (label_[v] == kOrphan) label_[v] = kNone;  // unreachable: nothing to join (cannot happen on a 6-connected solid)
        return moved;
    }

    void build(RefineResult& r) const {
        std::vector<int16_t> kept(label_.size());
        for (size_t v = 0; v < label_.size(); ++v) kept[v] = label_[v] >= 0 ? 1 : 0;
        r.kept = selectVoxels(s_, kept, 1);
        for (int16_t l : label_)
            if (l >= 0) r.labeling.label.push_back(uint16_t(l));
        recountLabeling(r.kept, r.labeling, n_);
    }

    const RefineInput& in_;
    const RefineOptions& o_;
    const Solid& s_;
    const VoxelLattice& L_;
    size_t n_ = 0;
    internal::TargetField field_;
    std::vector<char> droppable_, fixed_;
    std::vector<int32_t> index_;     // lattice -> voxel of s_, -1 where unoccupied
    std::vector<int32_t> cell_;      // [voxel][part]: target-space voxel of the image, -1 off the grid
    std::vector<float> unary_;       // [voxel][part]
    std::vector<int16_t> label_;
    std::vector<long long> site_;
    std::vector<int32_t> mirrorOf_;  // with `symmetric`: per voxel, its mirror image (-1: none); empty otherwise
    std::vector<int8_t> side_;       // ... and its side of the plane (+1 left, -1 right)
    bool alone_ = false;             // ... but the last settling sweeps decide each voxel alone
    // [target voxel][1 + part]: the voxel images in the target voxel, then of each part. One
    // record per target voxel, so that what a label is weighed against is one memory access.
    ZeroedArray<uint16_t> occupancy_;
    std::vector<int32_t> imagePixel_[2];  // [voxel * parts + part]: the pixel of each view its image shows in (-1: off the lattice)
    static constexpr uint32_t kSteps = 64;  // S(k) is taken as S(kSteps) beyond
    bool pixels_ = false;              // the pixel term is on (pixelCost)
    std::vector<uint32_t> shown_[2];   // [view][pixel]: voxel images shown there
    std::vector<uint32_t> shownBy_[2]; // [view][pixel * parts + part]: ... of each part
    std::vector<double> saturation_;   // S(k) for k <= kSteps
    std::vector<std::vector<uint32_t>> members_;  // while fitting: each part's voxels
    std::vector<RigidTransform> transforms_;  // the parts' transforms (moved by fitTransforms)
    std::vector<Vec3> sitePoints_;   // per part, the point its site voxel is nearest to
    double overlapWeight_ = 0.0;     // (b) now (dearer while settling)
    Box3 targetBox_;                 // around the target's voxel centres (for a global fit within it)
    std::vector<float> costs_[2];    // globalFit's scratch: a voxel's cost for the part and its partner (voxelCosts, by phase)
};

}  // namespace

RefineOptions refineOptionsFor(RefinePreset preset, double hollowVoxels) {
    RefineOptions o;
    o.hollowVoxels = hollowVoxels;
    o.method = preset == RefinePreset::None ? RefineMethod::None : RefineMethod::Icm;
    o.fitTransforms = preset == RefinePreset::Fit || preset == RefinePreset::Place;
    if (preset == RefinePreset::Place) {
        o.placeParts = true;
        o.placeShellBonus = 3.0;
        o.globalFit = true;
        o.latticeAligned = true;
        o.hullCost = 0.2;
        o.settleSweeps = 10;
        o.separateRounds = 1;  // measured: the truck's thighs 1.5 voxels inside each other before (docs/results.md)
        o.clearKept = true;
        o.symmetric = true;
        o.regionThickness = 0.5;
        o.maxSweeps = 4;  // measured: fewer sweeps between the fits design as well or better (docs/results.md)
        // measured (docs/results.md, "Pixels"): the silhouettes of the three paper scenes
        // rise, and the pixel reward above the cost serves the car best
        o.pixelCost = 5.0;
        o.pixelReward = 10.0;
        o.confineCost = 20.0;  // measured: the transformed poses free and no joint group locked (docs/results.md, "Confined")
        o.resite = true;  // measured: without it the pixel term cut the chair's front leg off its site, and the leg was lost (docs/results.md, "Pixels")
    }
    return o;
}

RefineResult refine(const RefineInput& in, const RefineOptions& o) {
    if (!in.source || !in.start || !in.targetSkeleton) throw std::invalid_argument("refine: source, start labels and target skeleton are required");
    const auto t0 = std::chrono::steady_clock::now();
    RefineResult r;
    if (o.method == RefineMethod::None) {
        r = keepLabels(*in.source, *in.start);
        r.transforms = in.transforms;
    } else {
        Refiner refiner(in, o);
        r = refiner.run();
    }
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return r;
}

}  // namespace transformable
