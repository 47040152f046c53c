#include "transformable/Objective.h"

#include "Incremental.h"
#include "LatticeSampling.h"
#include "PartProbes.h"
#include "Simd.h"
#include "TargetField.h"
#include "transformable/BoneTransform.h"
#include "transformable/Error.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>

namespace transformable {

unsigned parseTerms(const std::string& list, const std::string& what) {
    unsigned mask = 0;
    std::stringstream in(list);
    std::string item;
    while (std::getline(in, item, ',')) {
        item.erase(std::remove_if(item.begin(), item.end(), [](unsigned char c) { return std::isspace(c); }), item.end());
        if (item.empty()) continue;
        std::string up = item;
        for (auto& c : up) c = char(std::toupper(static_cast<unsigned char>(c)));
        if (up.size() != 2 || up[0] != 'Q' || up[1] < '1' || up[1] > '7')
            throw InputError("", what + ": unknown term '" + item + "' (use Q1 to Q7)");
        mask |= 1u << (up[1] - '1');
    }
    return mask;
}

std::string termsToString(unsigned terms) {
    std::string r;
    for (int i = 0; i < 7; ++i)
        if (terms & (1u << i)) r += std::string(r.empty() ? "" : ",") + "Q" + std::to_string(i + 1);
    return r;
}

namespace {

// A stride coprime with n, near the golden section: visiting i * stride mod n scatters points.
size_t scatterStride(size_t n) {
    if (n < 3) return 1;
    size_t s = size_t(double(n) * 0.6180339887) | 1;
    while (std::gcd(s, n) != 1) s += 2;
    return s % n == 0 ? 1 : s;
}

constexpr size_t kFirst = 16;  // scattered points of B tried before its cells
constexpr size_t kSeeds = 32;  // scattered points searched first, to lift the running max early

// The squared distance from p to each cell's box (0 inside), in float. Rounding is monotone,
// so no point of a cell lies closer (in float) than its cell's bound.
TRANSFORMABLE_AVX2_CLONES
void cellBounds(const internal::CloudView& B, float px, float py, float pz, float* lb) {
    const size_t nc = B.cells;
    for (size_t c = 0; c < nc; ++c) {
        const float dx = std::max(std::max(B.lox[c] - px, px - B.hix[c]), 0.0f);
        const float dy = std::max(std::max(B.loy[c] - py, py - B.hiy[c]), 0.0f);
        const float dz = std::max(std::max(B.loz[c] - pz, pz - B.hiz[c]), 0.0f);
        lb[c] = dx * dx + dy * dy + dz * dz;
    }
}

// The least squared distance from p to cell c's points, with the point in `at`.
float cellNearest(const internal::CloudView& B, size_t c, float px, float py, float pz, size_t& at) {
    float m = std::numeric_limits<float>::infinity();
    for (size_t j = B.begin[c], e = B.end[c]; j < e; ++j) {
        const float dx = B.cx[j] - px, dy = B.cy[j] - py, dz = B.cz[j] - pz;
        const float d = dx * dx + dy * dy + dz * dz;
        if (d < m) {
            m = d;
            at = j;
        }
    }
    return m;
}

// The squared distance from p to B, or, as soon as a point of B closer than sqrt(cmax)
// turns up, that point's squared distance (then < cmax), with the point in `hit`. The first
// chunk of B's scattered order usually holds such a point; otherwise the cells whose bound
// is below cmax are searched, and if none holds one, the exact minimum comes from the cells
// whose bound is below the least distance found so far. `lb`: scratch for one float per cell.
float nearestBelow(const internal::CloudView& B, float px, float py, float pz, float cmax, float hit[3], float* lb) {
    const size_t nb = B.points;
    float cmin = std::numeric_limits<float>::infinity();
    for (size_t j = 0; j < std::min(kFirst, B.seeds); ++j) {
        const float dx = B.x[j] - px, dy = B.y[j] - py, dz = B.z[j] - pz;
        const float d = dx * dx + dy * dy + dz * dz;
        if (d < cmax) {
            hit[0] = B.x[j];
            hit[1] = B.y[j];
            hit[2] = B.z[j];
            return d;
        }
        cmin = std::min(cmin, d);
    }
    if (nb <= kFirst) return cmin;
    const size_t nc = B.cells;
    cellBounds(B, px, py, pz, lb);
    constexpr float kSafe = 1.0f - 1e-5f;  // bounds are exact lower bounds; this only widens the search
    size_t at = 0;
    for (size_t c = 0; c < nc; ++c) {
        if (!(lb[c] * kSafe < cmax)) continue;
        const float m = cellNearest(B, c, px, py, pz, at);
        if (m < cmax) {
            hit[0] = B.cx[at];
            hit[1] = B.cy[at];
            hit[2] = B.cz[at];
            return m;
        }
        cmin = std::min(cmin, m);
    }
    for (size_t c = 0; c < nc; ++c)
        if (!(lb[c] * kSafe < cmax) && lb[c] * kSafe < cmin) cmin = std::min(cmin, cellNearest(B, c, px, py, pz, at));
    return cmin;
}

// max over a in A of min over b in B of |a - b|^2, starting from `floor2` (a running max
// from elsewhere); exact. A point a needs no exact distance once some b closer than the
// running max is found (early break, Taha and Hanbury 2015). A few scattered points of A
// come first, so the max rises early; then A is walked cell by cell and the b that served
// the previous a is tried first: a whole cell is passed over when its box lies within the
// running max of that b, and neighbouring a are usually served by it, at the cost of one
// distance. Only the a that raise the max need B's exact distance, and B's cells bound the
// search for it.
// `witness`: which point of A gave the result (an index into A.cx, kFirstPoint for A.first,
// or kNoWitness: the floor, or a seed without an index).
float directed2(const internal::CloudView& A, const internal::CloudView& B, float floor2, long& witness) {
    std::vector<float> lb(B.cells);
    float cmax = floor2;
    float hit[3] = {0, 0, 0};
    witness = internal::kNoWitness;
    auto raise = [&](float d, long who) {
        if (d < cmax) return;
        cmax = d;
        witness = who;
    };
    if (A.first) raise(nearestBelow(B, A.first[0], A.first[1], A.first[2], cmax, hit, lb.data()), internal::kFirstPoint);
    const size_t seeds = A.seeds;
    for (size_t i = 0; i < seeds; ++i)
        raise(nearestBelow(B, A.x[i], A.y[i], A.z[i], cmax, hit, lb.data()), A.seedAt ? long(A.seedAt[i]) : internal::kNoWitness);
    bool haveHit = false;
    for (size_t c = 0; c < A.cells; ++c) {
        if (haveHit) {
            // Every point of the cell lies closer to the hit than its box's farthest corner
            // (in float too: rounding is monotone), so none can raise the max.
            const float dx = std::max(std::abs(A.hix[c] - hit[0]), std::abs(hit[0] - A.lox[c]));
            const float dy = std::max(std::abs(A.hiy[c] - hit[1]), std::abs(hit[1] - A.loy[c]));
            const float dz = std::max(std::abs(A.hiz[c] - hit[2]), std::abs(hit[2] - A.loz[c]));
            if (dx * dx + dy * dy + dz * dz < cmax) continue;
        }
        for (size_t i = A.begin[c]; i < A.end[c]; ++i) {
            const float px = A.cx[i], py = A.cy[i], pz = A.cz[i];
            if (haveHit) {
                const float dx = hit[0] - px, dy = hit[1] - py, dz = hit[2] - pz;
                if (dx * dx + dy * dy + dz * dz < cmax) continue;
            }
            const float d = nearestBelow(B, px, py, pz, cmax, hit, lb.data());
            if (d < cmax) haveHit = true;
            else raise(d, long(i));
        }
    }
    return cmax;
}

// Sorts the points (px, py, pz) into the non-empty cells of a grid of cubes over their box,
// n / 8 cubes if the box were a cube (surfaces fill few of them, so a cell holds more; stable:
// points keep their order in a cell).
void makeCells(PointCloud& c, const std::vector<float>& px, const std::vector<float>& py, const std::vector<float>& pz) {
    const size_t n = px.size();
    c.start.assign(1, 0);
    if (n == 0) return;
    float lo[3] = {px[0], py[0], pz[0]}, hi[3] = {px[0], py[0], pz[0]};
    for (size_t k = 1; k < n; ++k) {
        const float p[3] = {px[k], py[k], pz[k]};
        for (int a = 0; a < 3; ++a) {
            lo[a] = std::min(lo[a], p[a]);
            hi[a] = std::max(hi[a], p[a]);
        }
    }
    const double extent = std::max({double(hi[0]) - lo[0], double(hi[1]) - lo[1], double(hi[2]) - lo[2]});
    const int per = std::clamp(int(std::lround(std::cbrt(double(n) / 8.0))), 1, 64);
    const double inv = extent > 0.0 ? double(per) / extent : 0.0;
    std::vector<uint32_t> key(n), count(size_t(per) * per * per + 1, 0);
    for (size_t k = 0; k < n; ++k) {
        const float p[3] = {px[k], py[k], pz[k]};
        int ix[3];
        for (int a = 0; a < 3; ++a) ix[a] = std::min(per - 1, int((double(p[a]) - lo[a]) * inv));
        key[k] = uint32_t((ix[2] * per + ix[1]) * per + ix[0]);
        ++count[key[k] + 1];
    }
    for (size_t b = 1; b < count.size(); ++b) count[b] += count[b - 1];
    c.cx.resize(n);
    c.cy.resize(n);
    c.cz.resize(n);
    std::vector<uint32_t> fill(count.begin(), count.end() - 1);
    for (size_t k = 0; k < n; ++k) {
        const uint32_t at = fill[key[k]]++;
        c.cx[at] = px[k];
        c.cy[at] = py[k];
        c.cz[at] = pz[k];
    }
    for (size_t b = 0; b + 1 < count.size(); ++b) {
        if (count[b] == count[b + 1]) continue;
        c.start.push_back(count[b + 1]);
        float l[3] = {c.cx[count[b]], c.cy[count[b]], c.cz[count[b]]}, h[3] = {l[0], l[1], l[2]};
        for (uint32_t j = count[b] + 1; j < count[b + 1]; ++j) {
            const float p[3] = {c.cx[j], c.cy[j], c.cz[j]};
            for (int a = 0; a < 3; ++a) {
                l[a] = std::min(l[a], p[a]);
                h[a] = std::max(h[a], p[a]);
            }
        }
        c.lox.push_back(l[0]);
        c.loy.push_back(l[1]);
        c.loz.push_back(l[2]);
        c.hix.push_back(h[0]);
        c.hiy.push_back(h[1]);
        c.hiz.push_back(h[2]);
    }
}

}  // namespace

PointCloud makePointCloud(const std::vector<Vec3>& points) {
    const size_t n = points.size();
    std::vector<float> px(n), py(n), pz(n);
    for (size_t k = 0; k < n; ++k) {
        px[k] = float(points[k].x);
        py[k] = float(points[k].y);
        pz[k] = float(points[k].z);
    }
    return makePointCloud(px, py, pz);
}

PointCloud makePointCloud(const std::vector<float>& px, const std::vector<float>& py, const std::vector<float>& pz) {
    if (py.size() != px.size() || pz.size() != px.size()) throw std::invalid_argument("makePointCloud: x, y and z differ in size");
    const size_t n = px.size(), stride = scatterStride(n), scattered = std::min(n, kSeeds);
    PointCloud c;
    c.x.resize(scattered);
    c.y.resize(scattered);
    c.z.resize(scattered);
    for (size_t k = 0, at = 0; k < scattered; ++k, at = (at + stride) % n) {
        c.x[k] = px[at];
        c.y[k] = py[at];
        c.z[k] = pz[at];
    }
    makeCells(c, px, py, pz);
    return c;
}

double hausdorff(const PointCloud& a, const PointCloud& b) {
    for (const PointCloud* c : {&a, &b}) {
        const size_t n = c->cx.size();
        if (c->cy.size() != n || c->cz.size() != n || c->x.size() != std::min(n, kSeeds) || c->y.size() != c->x.size() ||
            c->z.size() != c->x.size() || c->start.size() != c->lox.size() + 1 || c->start.back() != n)
            throw std::invalid_argument("hausdorff: a point cloud not built by makePointCloud");
    }
    return internal::hausdorff(internal::viewOf(a), internal::viewOf(b));
}

namespace internal {

CloudView viewOf(const PointCloud& c) {
    CloudView v;
    v.x = c.x.data();
    v.y = c.y.data();
    v.z = c.z.data();
    v.seeds = c.x.size();
    v.cx = c.cx.data();
    v.cy = c.cy.data();
    v.cz = c.cz.data();
    v.points = c.cx.size();
    v.begin = c.start.data();
    v.end = c.start.data() + 1;
    v.cells = c.lox.size();
    v.lox = c.lox.data();
    v.loy = c.loy.data();
    v.loz = c.loz.data();
    v.hix = c.hix.data();
    v.hiy = c.hiy.data();
    v.hiz = c.hiz.data();
    return v;
}

double hausdorff(const CloudView& a, const CloudView& b, long* witnessA, long* witnessB) {
    long wa = kNoWitness, wb = kNoWitness;
    double h = 0.0;
    if (a.points != 0 && b.points != 0) {
        const float h1 = directed2(a, b, 0.0f, wa);
        const float h2 = directed2(b, a, h1, wb);
        h = std::sqrt(double(std::max(h1, h2)));
    }
    if (witnessA) *witnessA = wa;
    if (witnessB) *witnessB = wb;
    return h;
}

}  // namespace internal

Objective::Objective(const Solid& source, const Solid* target, const Skeleton& targetSkeleton, const Plane& plane,
                     double ds, const ObjectiveOptions& options)
    : source_(source), targetSolid_(target), target_(targetSkeleton), plane_(plane), ds_(ds), options_(options) {
    bones_ = realBones(target_);
    if (bones_.empty()) throw std::invalid_argument("Objective: the skeleton has no real bone");
    const bool border = ((options_.terms & TermQ5) || options_.incremental) && internal::touchesBorder(source);
    if ((options_.terms & TermQ5) && border)
        throw std::invalid_argument("Objective: the source touches its lattice's border (voxelize with padding)");
    // The incremental state's preconditions (Incremental.h); otherwise every evaluation is full.
    const size_t most = size_t(std::numeric_limits<int32_t>::max());
    incrementalOk_ = options_.incremental && options_.volume == VolumeMode::Exact && options_.sites == SiteKind::Point &&
                      bones_.size() <= 64 && source.lattice.count() <= most &&
                      (!target || target->lattice.count() <= most) && !border;
    if ((options_.terms & TermQ6) && options_.weights.w6 > 0.0 && bones_.size() < 256) {
        field_ = std::make_shared<internal::TargetField>(
            internal::makeTargetField(source.lattice.h, target, target_, bones_, 0.25));
        // Surface voxels (less than half inside, or beside one that is), every k-th in lattice
        // order so that at most kSamples remain.
        constexpr size_t kSamples = 8192;
        std::vector<size_t> surface;
        for (size_t v = 0; v < source.size(); ++v)
            if (internal::onSurface(source, v)) surface.push_back(v);
        const size_t step = std::max<size_t>(1, (surface.size() + kSamples - 1) / kSamples);
        for (size_t k = 0; k < surface.size(); k += step)
            surface_.emplace_back(source.x[surface[k]], source.y[surface[k]], source.z[surface[k]]);
    }
    if ((options_.terms & TermQ7) && options_.weights.w7 > 0.0) silhouettes_ = makeSilhouettes(source, target);
}

std::shared_ptr<const Objective::Silhouettes> Objective::makeSilhouettes(const Solid& source, const Solid* target) const {
    auto sh = std::make_shared<Silhouettes>();
    Silhouettes& S = *sh;
    S.ex = glm::normalize(plane_.normal);
    Vec3 ey = options_.up - glm::dot(options_.up, S.ex) * S.ex;
    if (glm::length(ey) < 1e-9) ey = std::abs(S.ex.x) < 0.9 ? Vec3(1, 0, 0) : Vec3(0, 1, 0);
    S.ey = glm::normalize(ey - glm::dot(ey, S.ex) * S.ex);
    S.ez = glm::cross(S.ex, S.ey);
    const double h = source.lattice.h;
    // The target's points: its voxels at least half inside, or without a model the bone
    // capsules' voxels.
    std::vector<Vec3> points;
    if (target) {
        for (size_t v = 0; v < target->size(); ++v)
            if (target->weight[v] >= (kFullOccupancy + 1) / 2) points.emplace_back(target->x[v], target->y[v], target->z[v]);
    } else {
        const internal::TargetField f = internal::makeTargetField(h, nullptr, target_, bones_, 0.25);
        for (int k = 0; k < f.grid.nz; ++k)
            for (int j = 0; j < f.grid.ny; ++j)
                for (int i = 0; i < f.grid.nx; ++i)
                    if (f.outside[f.grid.index(i, j, k)] <= 0.0f) points.push_back(f.grid.centre(i, j, k));
    }
    if (points.empty()) return nullptr;
    Box3 box;
    auto frame = [&S](const Vec3& p) { return Vec3(glm::dot(p, S.ex), glm::dot(p, S.ey), glm::dot(p, S.ez)); };
    for (const Vec3& p : points) box.extend(frame(p));
    const Vec3 size = box.max - box.min;
    S.pixel = 2.5 * h;
    S.lo = box.min - 0.5 * size;  // room for half the target's size on each side
    S.nu = int(std::ceil(2.0 * size.x / S.pixel)) + 2;
    S.nv = int(std::ceil(2.0 * size.y / S.pixel)) + 2;
    S.nw = int(std::ceil(2.0 * size.z / S.pixel)) + 2;
    S.front.assign(size_t(S.nu) * size_t(S.nv), 0);
    S.side.assign(size_t(S.nw) * size_t(S.nv), 0);
    for (const Vec3& p : points) {
        const Vec3 f = (frame(p) - S.lo) / S.pixel;
        const int u = std::clamp(int(f.x), 0, S.nu - 1), v = std::clamp(int(f.y), 0, S.nv - 1), w = std::clamp(int(f.z), 0, S.nw - 1);
        S.front[size_t(v) * size_t(S.nu) + size_t(u)] = 1;
        S.side[size_t(v) * size_t(S.nw) + size_t(w)] = 1;
    }
    const VoxelLattice& l = source.lattice;
    for (size_t v = 0; v < source.size(); ++v) {
        const auto c = l.ijk(source.voxel[v]);
        if (source.weight[v] >= (kFullOccupancy + 1) / 2 && c[0] % 2 == 0 && c[1] % 2 == 0 && c[2] % 2 == 0)
            S.samples.push_back(uint32_t(v));
    }
    return sh;
}

double Objective::silhouetteIou(const Labeling& lab, const std::vector<RigidTransform>& transforms) const {
    const Silhouettes& S = *silhouettes_;
    std::vector<char> front(S.front.size(), 0), side(S.side.size(), 0);
    std::vector<RigidTransform> toFrame(transforms.size());
    const glm::dmat3 F = glm::transpose(glm::dmat3(S.ex, S.ey, S.ez));  // rows: the frame's axes
    for (size_t i = 0; i < transforms.size(); ++i) {
        toFrame[i].rotation = F * transforms[i].rotation;
        toFrame[i].translation = (F * transforms[i].translation - S.lo) / S.pixel;
        toFrame[i].rotation = toFrame[i].rotation / S.pixel;
    }
    for (uint32_t v : S.samples) {
        const Vec3 f = toFrame[lab.label[v]].apply(Vec3(source_.x[v], source_.y[v], source_.z[v]));
        const int u = std::clamp(int(f.x), 0, S.nu - 1), y = std::clamp(int(f.y), 0, S.nv - 1), w = std::clamp(int(f.z), 0, S.nw - 1);
        front[size_t(y) * size_t(S.nu) + size_t(u)] = 1;
        side[size_t(y) * size_t(S.nw) + size_t(w)] = 1;
    }
    auto iou = [](const std::vector<char>& a, const std::vector<char>& b) {
        size_t both = 0, either = 0;
        for (size_t i = 0; i < a.size(); ++i) {
            both += a[i] && b[i];
            either += a[i] || b[i];
        }
        return either ? double(both) / double(either) : 1.0;
    };
    return 0.5 * (iou(front, S.front) + iou(side, S.side));
}

std::vector<Site> Objective::sites(const Skeleton& s) const {
    std::vector<Site> r;
    for (int b : bones_) {
        const Vec3 a = s.joints[size_t(s.bones[size_t(b)].from)].position;
        const Vec3 c = s.joints[size_t(s.bones[size_t(b)].to)].position;
        if (options_.sites == SiteKind::Segment) r.push_back(Site{a, c});
        else r.push_back(Site{0.5 * (a + c), 0.5 * (a + c)});
    }
    return r;
}

std::vector<Cylinder> Objective::cylinders(const Skeleton& s) const {
    std::vector<Cylinder> r;
    for (int b : bones_)
        r.push_back(boneCylinder(s.joints[size_t(s.bones[size_t(b)].from)].position,
                                 s.joints[size_t(s.bones[size_t(b)].to)].position));
    return r;
}

Objective::~Objective() = default;

const Labeling& Objective::labeling() const { return incremental_ ? incremental_->labeling() : labeling_; }

Labeling Objective::takeLabeling(const Skeleton& s) {
    if (incremental_) {
        Labeling out = std::move(*incremental_).takeLabeling(sites(s));
        incremental_.reset();
        return out;
    }
    Labeling out = std::move(labeling_);
    labeling_ = Labeling();
    labelVoronoi(source_, sites(s), out);  // the solid's size fixes the tables: they are reused as they are
    return out;
}

Objective::Reach Objective::lastReach() const {
    Reach r;
    if (!incremental_) return r;
    r.bricks = incremental_->bricks();
    r.bricksRelabelled = incremental_->bricksRelabelled();
    r.voxelsRelabelled = incremental_->voxelsRelabelled();
    return r;
}

void Objective::accept() {
    if (incremental_) incremental_->accept();
}

ObjectiveTerms Objective::evaluate(const Skeleton& s) {
    if (incrementalOk_)
        return evaluateIncremental(s);
    labelVoronoi(source_, sites(s), labeling_);
    return evaluate(s, labeling_);
}

ObjectiveTerms Objective::evaluateIncremental(const Skeleton& s) {
    const unsigned t = options_.terms;
    const bool needTransforms = t & (TermQ2 | TermQ3 | TermQ5 | TermQ6 | TermQ7);
    std::vector<RigidTransform> transforms;
    if (needTransforms) transforms = partTransforms(s, target_, plane_.normal);
    if (!incremental_) {
        internal::Incremental::Config c;
        c.source = &source_;
        c.target = targetSolid_ && (t & TermQ3) ? targetSolid_ : nullptr;
        c.parts = bones_.size();
        c.cylinders = t & TermQ1;
        c.transforms = t & (TermQ2 | TermQ3);
        c.surfaces = t & TermQ5;
        incremental_ = std::make_unique<internal::Incremental>(c);
    }
    incremental_->update(sites(s), t & TermQ1 ? cylinders(s) : std::vector<Cylinder>(),
                         t & (TermQ2 | TermQ3 | TermQ5) ? transforms : std::vector<RigidTransform>());
    ObjectiveTerms q = terms(s, incremental_->labeling(), transforms, incremental_->figures());
    if (t & TermQ5)
        for (double d : incremental_->pairDistances()) q.q5 += options_.weights.w5 * 2.0 * (d < 0.0 ? ds_ : d) / ds_;
    return q;
}

ObjectiveTerms Objective::evaluate(const Skeleton& s, const Labeling& lab, const std::vector<RigidTransform>* given) {
    const unsigned t = options_.terms;
    const bool useTarget = targetSolid_ && (t & TermQ3);
    std::vector<RigidTransform> transforms;
    if (given) transforms = *given;
    else if (t & (TermQ2 | TermQ3 | TermQ5 | TermQ6 | TermQ7)) transforms = partTransforms(s, target_, plane_.normal);
    PartQuery pq;
    pq.source = &source_;
    pq.labeling = &lab;
    pq.mode = options_.volume;
    if (t & TermQ1) pq.cylinders = cylinders(s);
    if (t & (TermQ2 | TermQ3)) pq.transforms = transforms;
    if (useTarget) pq.target = targetSolid_;
    const PartFigures f = measureParts(pq);
    ObjectiveTerms q = terms(s, lab, transforms, f);
    if (t & TermQ5) q.q5 = q5(lab, transforms);
    return q;
}

ObjectiveTerms Objective::terms(const Skeleton& s, const Labeling& lab, const std::vector<RigidTransform>& transforms,
                                const PartFigures& f) const {
    const size_t n = bones_.size();
    const unsigned t = options_.terms;
    const ObjectiveWeights& w = options_.weights;
    const bool useTarget = targetSolid_ && (t & TermQ3);
    ObjectiveTerms q;
    const double V = f.sourceVolume;

    if (t & TermQ1)
        for (size_t i = 0; i < n; ++i) q.q1 += w.w1 * (1.0 - f.inCylinder[i] / V) + w.w1p * f.outCylinder[i] / V;
    if (t & TermQ2)
        for (size_t i = 0; i < n; ++i)
            for (size_t j = 0; j < n; ++j)
                if (i != j) q.q2 += w.w2 * f.overlap[i * n + j] / V;
    if (useTarget)
        for (size_t i = 0; i < n; ++i) q.q3 += w.w3 * (1.0 - f.inTarget[i] / V);
    if (t & TermQ4) {
        for (int b : bones_) {
            const double len = s.boneLength(b);
            q.q4 += w.w4 * (1.0 - std::acos(-1.0) * len * len * len / 36.0 / V);
        }
        q.q4 += w.w4p * (1.0 - s.bounds().volume() / V);
    }
    if (silhouettes_) q.q7 = w.w7 * 100.0 * (1.0 - silhouetteIou(lab, transforms));
    if (field_ && !surface_.empty()) {
        // Q6: the surface voxels' best placement by any part, against the target field.
        constexpr float kReach = 8.0f;
        const uint64_t sum = tbb::parallel_reduce(
            tbb::blocked_range<size_t>(0, surface_.size(), 512), uint64_t(0),
            [&](const tbb::blocked_range<size_t>& r, uint64_t acc) {
                for (size_t k = r.begin(); k != r.end(); ++k) {
                    float best = kReach;
                    for (size_t i = 0; i < n && best > 0.0f; ++i)
                        best = std::min(best, field_->distance(transforms[i].apply(surface_[k]), kReach));
                    acc += uint64_t(std::lround(double(best) / kReach * 65535.0));  // integer: thread-independent
                }
                return acc;
            },
            [](uint64_t a, uint64_t b) { return a + b; });
        q.q6 = w.w6 * 100.0 * double(sum) / 65535.0 / double(surface_.size());
    }
    return q;
}

double Objective::q5(const Labeling& lab, const std::vector<RigidTransform>& transforms) const {
    const size_t n = bones_.size();
    // Surface voxels of each part (a 6-neighbour outside the part), moved by Ti.
    // Fixed blocks gathered in block order: the same lists on any thread count.
    constexpr size_t kBlock = 8192;
    const size_t blocks = (source_.size() + kBlock - 1) / kBlock;
    std::vector<std::vector<std::vector<uint32_t>>> found(blocks, std::vector<std::vector<uint32_t>>(n));
    tbb::parallel_for(size_t(0), blocks, [&](size_t b) {
        const size_t end = std::min(source_.size(), (b + 1) * kBlock);
        for (size_t v = b * kBlock; v < end; ++v)
            if (internal::onPartSurface(source_, lab, v)) found[b][lab.label[v]].push_back(uint32_t(v));
    });
    // Each part's surface moved by Ti, as float coordinates (what makePointCloud keeps).
    std::vector<PointCloud> clouds(n);
    tbb::parallel_for(size_t(0), n, [&](size_t i) {
        size_t count = 0;
        for (size_t b = 0; b < blocks; ++b) count += found[b][i].size();
        std::vector<float> x(count), y(count), z(count);
        size_t k = 0;
        for (size_t b = 0; b < blocks; ++b)
            for (uint32_t v : found[b][i]) {
                const Vec3 p = transforms[i].apply(Vec3(source_.x[v], source_.y[v], source_.z[v]));
                x[k] = float(p.x);
                y[k] = float(p.y);
                z[k] = float(p.z);
                ++k;
            }
        clouds[i] = makePointCloud(x, y, z);
    });
    std::vector<std::pair<size_t, size_t>> pairs;
    for (size_t i = 0; i < n; ++i)
        for (size_t j = i + 1; j < n; ++j) pairs.emplace_back(i, j);
    std::vector<double> h(pairs.size(), 0.0);
    tbb::parallel_for(size_t(0), pairs.size(), [&](size_t k) {
        const size_t i = pairs[k].first, j = pairs[k].second;
        // A missing part is a gap as large as the model.
        h[k] = clouds[i].x.empty() || clouds[j].x.empty() ? ds_ : hausdorff(clouds[i], clouds[j]);
    });
    double q = 0.0;
    for (double d : h) q += options_.weights.w5 * 2.0 * d / ds_;  // ordered pairs (i, j) and (j, i)
    return q;
}

QualityMetrics measureQuality(const Solid& source, const Labeling& lab, const std::vector<RigidTransform>& transforms,
                              const Solid* target) {
    QualityMetrics m;
    const size_t n = lab.labels();
    const double V = source.volume();
    uint64_t partSum = 0;
    for (uint64_t w : lab.weight) partSum += w;
    m.partsVolumeFraction = double(partSum) / double(source.weightSum);

    // A lattice of the source's voxel size over the moved parts and the target.
    std::vector<Box3> moved(n);
    Box3 all;
    for (size_t i = 0; i < n; ++i) {
        if (lab.bounds[i].empty()) continue;
        moved[i] = transformedBox(lab.bounds[i], transforms[i]);
        all.extend(moved[i].min);
        all.extend(moved[i].max);
    }
    if (target) {
        const Box3 tb = target->lattice.bounds();
        all.extend(tb.min);
        all.extend(tb.max);
    }
    const VoxelLattice grid = VoxelLattice::covering(all, source.lattice.h, 1);
    std::vector<RigidTransform> back(n);
    for (size_t i = 0; i < n; ++i) back[i] = transforms[i].inverse();

    struct Sums {
        uint64_t twoOrMore = 0, both = 0, either = 0;
    };
    const Sums s = tbb::parallel_reduce(
        tbb::blocked_range<int>(0, grid.nz), Sums{},
        [&](const tbb::blocked_range<int>& r, Sums acc) {
            for (int k = r.begin(); k != r.end(); ++k)
                for (int j = 0; j < grid.ny; ++j)
                    for (int i = 0; i < grid.nx; ++i) {
                        const Vec3 y = grid.centre(i, j, k);
                        uint32_t top1 = 0, top2 = 0;
                        for (size_t p = 0; p < n; ++p) {
                            if (!moved[p].contains(y)) continue;
                            const Vec3 z = back[p].apply(y);
                            const long long idx = internal::voxelAt(source.lattice, z.x, z.y, z.z);
                            if (idx < 0 || lab.dense[size_t(idx)] != p + 1) continue;
                            const uint32_t o = source.occupancy[size_t(idx)];
                            if (o > top1) {
                                top2 = top1;
                                top1 = o;
                            } else if (o > top2) {
                                top2 = o;
                            }
                        }
                        acc.twoOrMore += top2;
                        if (target) {
                            const uint32_t t = internal::sampleFixed(*target, y.x, y.y, y.z);
                            acc.both += std::min(top1, t);
                            acc.either += std::max(top1, t);
                        }
                    }
            return acc;
        },
        [](Sums a, const Sums& b) {
            a.twoOrMore += b.twoOrMore;
            a.both += b.both;
            a.either += b.either;
            return a;
        });
    const double unit = grid.voxelVolume() / kFullOccupancy;
    m.selfCollisionFraction = double(s.twoOrMore) * unit / V;
    if (target && s.either > 0) m.targetIou = double(s.both) / double(s.either);
    return m;
}

}  // namespace transformable
