#include "transformable/Collision.h"

#include "DistanceTransform.h"
#include "EmbreeScene.h"
#include "LatticeSampling.h"

#include <embree3/rtcore.h>

#include <functional>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <set>
#include <stdexcept>

namespace transformable {

namespace {

// Peels `layers` voxel layers off every region of `mark` (non-zero values, one per part):
// a marked voxel with a 6-neighbour of another value is cleared, once per layer.
template <typename T>
void peel(std::vector<T>& mark, const Solid& s, int layers) {
    const VoxelLattice& l = s.lattice;
    const long long off[6] = {1, -1, l.nx, -(long long)l.nx, (long long)l.nx * l.ny, -(long long)l.nx * l.ny};
    for (int layer = 0; layer < layers; ++layer) {
        std::vector<T> next = mark;
        for (size_t v = 0; v < s.size(); ++v) {
            const size_t idx = s.voxel[v];
            if (!mark[idx]) continue;
            for (long long o : off)
                if (mark[size_t((long long)idx + o)] != mark[idx]) {
                    next[idx] = 0;
                    break;
                }
        }
        mark.swap(next);
    }
}

class EmbreeChecker final : public CollisionChecker {
public:
    explicit EmbreeChecker(const std::vector<TriangleMesh>& meshes) {
        device_ = rtcNewDevice(nullptr);
        if (!device_) throw std::runtime_error("Embree: cannot create a device");
        for (const TriangleMesh& m : meshes) {
            Part p;
            p.mesh = m;
            p.box = m.bounds();
            std::set<std::pair<uint32_t, uint32_t>> edges;
            for (const auto& t : m.triangles)
                for (int k = 0; k < 3; ++k) {
                    const uint32_t a = t[size_t(k)], b = t[size_t((k + 1) % 3)];
                    edges.insert({std::min(a, b), std::max(a, b)});
                }
            p.edges.assign(edges.begin(), edges.end());
            for (const auto& e : p.edges) {
                Box3 eb;
                eb.extend(m.vertices[e.first]);
                eb.extend(m.vertices[e.second]);
                p.edgeBoxes.push_back(eb);
            }
            buildEdgeTree(p);
            p.scene = rtcNewScene(device_);
            if (!m.triangles.empty()) internal::addTriangles(device_, p.scene, m);
            rtcCommitScene(p.scene);
            parts_.push_back(std::move(p));
        }
    }
    ~EmbreeChecker() override {
        for (auto& p : parts_) rtcReleaseScene(p.scene);
        rtcReleaseDevice(device_);
    }
    size_t parts() const override { return parts_.size(); }

    bool collide(int a, const RigidTransform& ta, int b, const RigidTransform& tb) const override {
        const Part& A = parts_[size_t(a)];
        const Part& B = parts_[size_t(b)];
        if (A.mesh.triangles.empty() || B.mesh.triangles.empty()) return false;
        const RigidTransform aToB = ta.then(tb.inverse()), bToA = aToB.inverse();
        const Box3 aInB = transformedBox(A.box, aToB);
        if (!boxesOverlap(aInB, B.box)) return false;
        return edgesHit(A, aToB, B) || edgesHit(B, bToA, A) || inside(A, aToB, B) || inside(B, bToA, A);
    }

private:
    // A bounding-box tree over a part's edges (in its own frame): a node holds edges
    // [first, first + count) when a leaf, else its children follow at node + 1 and `right`.
    struct EdgeNode {
        Box3 box;
        uint32_t first = 0, count = 0, right = 0;
    };

    struct Part {
        TriangleMesh mesh;
        Box3 box;
        std::vector<std::pair<uint32_t, uint32_t>> edges;
        std::vector<Box3> edgeBoxes;  // in the part's own frame, in tree order
        std::vector<EdgeNode> nodes;
        RTCScene scene = nullptr;
    };

    // Reorders the part's edges into a median-split tree, leaves of at most 8 edges.
    static void buildEdgeTree(Part& p) {
        std::vector<uint32_t> order(p.edges.size());
        for (uint32_t i = 0; i < order.size(); ++i) order[i] = i;
        p.nodes.clear();
        std::function<void(uint32_t, uint32_t)> build = [&](uint32_t first, uint32_t count) {
            const size_t at = p.nodes.size();
            p.nodes.emplace_back();
            Box3 box;
            for (uint32_t i = first; i < first + count; ++i) {
                box.extend(p.edgeBoxes[order[i]].min);
                box.extend(p.edgeBoxes[order[i]].max);
            }
            p.nodes[at].box = box;
            if (count <= 8) {
                p.nodes[at].first = first;
                p.nodes[at].count = count;
                return;
            }
            const Vec3 size = box.size();
            const int axis = size.x >= size.y && size.x >= size.z ? 0 : size.y >= size.z ? 1 : 2;
            const uint32_t half = count / 2;
            std::nth_element(order.begin() + first, order.begin() + first + half, order.begin() + first + count,
                             [&](uint32_t a, uint32_t b) {
                                 return p.edgeBoxes[a].min[axis] + p.edgeBoxes[a].max[axis] <
                                        p.edgeBoxes[b].min[axis] + p.edgeBoxes[b].max[axis];
                             });
            build(first, half);
            p.nodes[at].right = uint32_t(p.nodes.size());
            build(first + half, count - half);
        };
        if (!order.empty()) build(0, uint32_t(order.size()));
        std::vector<std::pair<uint32_t, uint32_t>> edges(order.size());
        std::vector<Box3> boxes(order.size());
        for (size_t i = 0; i < order.size(); ++i) edges[i] = p.edges[order[i]], boxes[i] = p.edgeBoxes[order[i]];
        p.edges.swap(edges);
        p.edgeBoxes.swap(boxes);
    }

    // Does an edge of `from`, moved into `to`'s frame, cross `to`'s triangles?
    static bool edgesHit(const Part& from, const RigidTransform& m, const Part& to) {
        RTCIntersectContext context;
        rtcInitIntersectContext(&context);
        // The other part's box seen from `from`: edges outside it cannot hit.
        const Box3 reach = transformedBox(to.box, m.inverse());
        if (from.nodes.empty()) return false;
        uint32_t stack[64];
        int top = 0;
        stack[top++] = 0;
        while (top > 0) {
            const EdgeNode& node = from.nodes[stack[--top]];
            if (!boxesOverlap(node.box, reach)) continue;
            // Tighter when the parts are turned: the node's box seen from `to`.
            if (!boxesOverlap(transformedBox(node.box, m), to.box)) continue;
            if (node.count == 0) {
                const uint32_t here = uint32_t(&node - from.nodes.data());
                stack[top++] = node.right;
                stack[top++] = here + 1;
                continue;
            }
            if (leafHits(from, node, reach, m, to, context)) return true;
        }
        return false;
    }

    // The leaf's edges (at most 8) that can reach `to`, moved into its frame, cast as one
    // packet of rays from one end to the other: does any cross `to`'s triangles?
    static bool leafHits(const Part& from, const EdgeNode& leaf, const Box3& reach, const RigidTransform& m,
                         const Part& to, RTCIntersectContext& context) {
        RTCRay8 rays;
        alignas(32) int valid[8];
        int active = 0;
        for (int i = 0; i < 8; ++i) {
            valid[i] = 0;
            rays.tnear[i] = 0.0f;
            rays.tfar[i] = 1.0f;
            rays.mask[i] = 0xFFFFFFFFu;
            rays.flags[i] = 0;
            rays.time[i] = 0.0f;
            rays.org_x[i] = rays.org_y[i] = rays.org_z[i] = 0.0f;
            rays.dir_x[i] = rays.dir_y[i] = rays.dir_z[i] = 0.0f;
            rays.id[i] = unsigned(i);
        }
        for (uint32_t k = leaf.first; k < leaf.first + leaf.count; ++k) {
            if (!boxesOverlap(from.edgeBoxes[k], reach)) continue;
            const auto& e = from.edges[k];
            const Vec3 p = m.apply(from.mesh.vertices[e.first]), q = m.apply(from.mesh.vertices[e.second]);
            Box3 seg;
            seg.extend(p);
            seg.extend(q);
            if (!boxesOverlap(seg, to.box)) continue;
            rays.org_x[active] = float(p.x);
            rays.org_y[active] = float(p.y);
            rays.org_z[active] = float(p.z);
            rays.dir_x[active] = float(q.x - p.x);
            rays.dir_y[active] = float(q.y - p.y);
            rays.dir_z[active] = float(q.z - p.z);
            valid[active++] = -1;
        }
        if (active == 0) return false;
        rtcOccluded8(valid, to.scene, &context, &rays);
        for (int i = 0; i < active; ++i)
            if (rays.tfar[i] < 0.0f) return true;  // Embree marks an occluded ray with tfar = -inf
        return false;
    }

    // Is one vertex of `from` (moved into `to`'s frame) inside `to`, by crossing parity?
    static bool inside(const Part& from, const RigidTransform& m, const Part& to) {
        const Vec3 p = m.apply(from.mesh.vertices[from.mesh.triangles[0][0]]);
        if (!to.box.contains(p)) return false;
        RTCIntersectContext context;
        rtcInitIntersectContext(&context);
        int crossings = 0;
        float tnear = 0.0f;
        for (int guard = 0; guard < 10000; ++guard) {
            RTCRayHit rh;
            rh.ray.org_x = float(p.x);
            rh.ray.org_y = float(p.y);
            rh.ray.org_z = float(p.z);
            rh.ray.dir_x = 0.5773503f;  // an oblique direction, off the lattice axes
            rh.ray.dir_y = 0.6172134f;
            rh.ray.dir_z = 0.5345225f;
            rh.ray.tnear = tnear;
            rh.ray.tfar = std::numeric_limits<float>::infinity();
            rh.ray.mask = 0xFFFFFFFFu;
            rh.ray.flags = 0;
            rh.ray.time = 0.0f;
            rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
            rtcIntersect1(to.scene, &context, &rh);
            if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) break;
            ++crossings;
            tnear = rh.ray.tfar * (1.0f + 1e-6f) + 1e-7f;
        }
        return crossings % 2 == 1;
    }

    RTCDevice device_ = nullptr;
    std::vector<Part> parts_;
};

class VoxelChecker final : public CollisionChecker {
public:
    // `near`: each part grown by one voxel instead of peeled (layers is then 0).
    VoxelChecker(const Solid& s, const Labeling& lab, int layers, bool near) : lattice_(s.lattice), near_(near) {
        const size_t n = lab.labels();
        mark_.assign(s.lattice.count(), 0);
        for (size_t v = 0; v < s.size(); ++v)
            if (s.weight[v] >= (kFullOccupancy + 1) / 2) mark_[s.voxel[v]] = uint16_t(lab.label[v] + 1);
        peel(mark_, s, layers);
        points_.resize(n);
        boxes_.resize(n);
        for (size_t v = 0; v < s.size(); ++v) {
            const uint16_t m = mark_[s.voxel[v]];
            if (!m) continue;
            const Vec3 c(s.x[v], s.y[v], s.z[v]);
            points_[m - 1u].push_back(c);
            boxes_[m - 1u].extend(c - Vec3(0.5 * s.lattice.h));
            boxes_[m - 1u].extend(c + Vec3(0.5 * s.lattice.h));
        }
    }
    size_t parts() const override { return points_.size(); }

    bool collide(int a, const RigidTransform& ta, int b, const RigidTransform& tb) const override {
        const RigidTransform aToB = ta.then(tb.inverse());
        Box3 grown = boxes_[size_t(b)];
        if (near_) {
            grown.min -= Vec3(lattice_.h);
            grown.max += Vec3(lattice_.h);
        }
        if (!boxesOverlap(transformedBox(boxes_[size_t(a)], aToB), grown)) return false;
        const uint16_t want = uint16_t(b + 1);
        for (const Vec3& p : points_[size_t(a)]) {
            const Vec3 q = aToB.apply(p);
            if (!near_) {
                if (at(q) == want) return true;
            } else {
                for (int dz = -1; dz <= 1; ++dz)
                    for (int dy = -1; dy <= 1; ++dy)
                        for (int dx = -1; dx <= 1; ++dx)
                            if (at(q + lattice_.h * Vec3(dx, dy, dz)) == want) return true;
            }
        }
        return false;
    }

private:
    uint16_t at(const Vec3& p) const {
        const Vec3 f = (p - lattice_.origin) / lattice_.h + Vec3(0.5);
        if (!(f.x >= 0 && f.y >= 0 && f.z >= 0)) return 0;
        const int i = int(f.x), j = int(f.y), k = int(f.z);
        if (i >= lattice_.nx || j >= lattice_.ny || k >= lattice_.nz) return 0;
        return mark_[lattice_.index(i, j, k)];
    }

    VoxelLattice lattice_;
    bool near_;
    std::vector<uint16_t> mark_;             // part + 1 per lattice voxel, after peeling
    std::vector<std::vector<Vec3>> points_;  // voxel centres of each (peeled) part
    std::vector<Box3> boxes_;
};

class PartSolidsChecker final : public CollisionChecker {
public:
    PartSolidsChecker(const std::vector<Solid>& parts, int layers) {
        for (const Solid& s : parts) {
            Part p;
            p.lattice = s.lattice;
            p.inside.assign(s.lattice.count(), 0);
            for (size_t v = 0; v < s.size(); ++v)
                if (s.weight[v] >= (kFullOccupancy + 1) / 2) p.inside[s.voxel[v]] = 1;
            peel(p.inside, s, layers);
            for (size_t v = 0; v < s.size(); ++v)
                if (p.inside[s.voxel[v]]) {
                    const Vec3 c(s.x[v], s.y[v], s.z[v]);
                    p.points.push_back(c);
                    p.box.extend(c - Vec3(0.5 * s.lattice.h));
                    p.box.extend(c + Vec3(0.5 * s.lattice.h));
                }
            parts_.push_back(std::move(p));
        }
    }
    size_t parts() const override { return parts_.size(); }
    bool collide(int a, const RigidTransform& ta, int b, const RigidTransform& tb) const override {
        const Part& A = parts_[size_t(a)];
        const Part& B = parts_[size_t(b)];
        const RigidTransform aToB = ta.then(tb.inverse());
        if (!boxesOverlap(transformedBox(A.box, aToB), B.box)) return false;
        for (const Vec3& p : A.points) {
            const Vec3 f = (aToB.apply(p) - B.lattice.origin) / B.lattice.h + Vec3(0.5);
            if (!(f.x >= 0 && f.y >= 0 && f.z >= 0)) continue;
            const int i = int(f.x), j = int(f.y), k = int(f.z);
            if (i >= B.lattice.nx || j >= B.lattice.ny || k >= B.lattice.nz) continue;
            if (B.inside[B.lattice.index(i, j, k)]) return true;
        }
        return false;
    }

private:
    struct Part {
        VoxelLattice lattice;
        std::vector<uint8_t> inside;
        std::vector<Vec3> points;
        Box3 box;
    };
    std::vector<Part> parts_;
};

// The check's test (docs/design.md decision 13): the parts' voxels overlap and no shift of one
// voxel along any of the 26 lattice directions takes them apart. Each part keeps its voxel
// centres at least half inside and a code per voxel of a lattice one voxel wider than they
// are: 2 on such a voxel, 1 next to one (26-neighbourhood), 0 elsewhere. A shift of at most a
// voxel moves a point's voxel by at most one along each axis, so only the points coded 1 or 2
// in the other part can land inside it after one: the shifts are tried on those alone.
class SeparationChecker final : public CollisionChecker {
public:
    explicit SeparationChecker(const std::vector<Solid>& parts) {
        const uint16_t half = uint16_t((kFullOccupancy + 1) / 2);
        for (const Solid& s : parts) {
            Part p;
            int lo[3] = {s.lattice.nx, s.lattice.ny, s.lattice.nz}, hi[3] = {-1, -1, -1};
            for (size_t v = 0; v < s.size(); ++v) {
                if (s.weight[v] < half) continue;
                const auto ijk = s.lattice.ijk(s.voxel[v]);
                for (int c = 0; c < 3; ++c) lo[c] = std::min(lo[c], ijk[size_t(c)]), hi[c] = std::max(hi[c], ijk[size_t(c)]);
            }
            if (hi[0] >= 0) {
                p.lattice.h = s.lattice.h;
                p.lattice.origin = s.lattice.centre(lo[0] - 1, lo[1] - 1, lo[2] - 1);
                p.lattice.nx = hi[0] - lo[0] + 3;
                p.lattice.ny = hi[1] - lo[1] + 3;
                p.lattice.nz = hi[2] - lo[2] + 3;
                p.code.assign(p.lattice.count(), 0);
                std::vector<std::pair<int, Vec3>> byBlock;  // block index, voxel centre
                const int bx = (p.lattice.nx + kBlock - 1) / kBlock, by = (p.lattice.ny + kBlock - 1) / kBlock;
                for (size_t v = 0; v < s.size(); ++v) {
                    if (s.weight[v] < half) continue;
                    const auto ijk = s.lattice.ijk(s.voxel[v]);
                    const int i = ijk[0] - lo[0] + 1, j = ijk[1] - lo[1] + 1, k = ijk[2] - lo[2] + 1;
                    for (int dz = -1; dz <= 1; ++dz)
                        for (int dy = -1; dy <= 1; ++dy)
                            for (int dx = -1; dx <= 1; ++dx) {
                                uint8_t& c = p.code[p.lattice.index(i + dx, j + dy, k + dz)];
                                c = std::max<uint8_t>(c, 1);  // never lowers a 2
                            }
                    p.code[p.lattice.index(i, j, k)] = 2;
                    byBlock.emplace_back(i / kBlock + bx * (j / kBlock + by * (k / kBlock)), Vec3(s.x[v], s.y[v], s.z[v]));
                }
                std::stable_sort(byBlock.begin(), byBlock.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
                for (size_t n = 0; n < byBlock.size(); ++n) {
                    const Vec3& c = byBlock[n].second;
                    if (n == 0 || byBlock[n].first != byBlock[n - 1].first) p.blocks.push_back({Box3{}, uint32_t(n), uint32_t(n)});
                    Block& b = p.blocks.back();
                    b.box.extend(c - Vec3(0.5 * s.lattice.h));
                    b.box.extend(c + Vec3(0.5 * s.lattice.h));
                    ++b.end;
                    p.points.push_back(c);
                    p.box.extend(c - Vec3(0.5 * s.lattice.h));
                    p.box.extend(c + Vec3(0.5 * s.lattice.h));
                }
                p.grown = p.box;
                p.grown.min -= Vec3(s.lattice.h);
                p.grown.max += Vec3(s.lattice.h);
            }
            parts_.push_back(std::move(p));
        }
        for (int z = -1; z <= 1; ++z)
            for (int y = -1; y <= 1; ++y)
                for (int x = -1; x <= 1; ++x)
                    if (x || y || z) shifts_.push_back(Vec3(x, y, z) * (1.0 / std::sqrt(double(x * x + y * y + z * z))));
    }
    size_t parts() const override { return parts_.size(); }

    bool collide(int a, const RigidTransform& ta, int b, const RigidTransform& tb) const override {
        // The part with fewer points probes the other, so that the answer does not depend on
        // the order of a and b.
        if (parts_[size_t(b)].points.size() < parts_[size_t(a)].points.size() ||
            (parts_[size_t(b)].points.size() == parts_[size_t(a)].points.size() && b < a))
            return collide(b, tb, a, ta);
        const Part& A = parts_[size_t(a)];
        const Part& B = parts_[size_t(b)];
        if (A.points.empty() || B.points.empty()) return false;
        const RigidTransform aToB = ta.then(tb.inverse());
        if (!boxesOverlap(transformedBox(A.box, aToB), B.box)) return false;
        // A's points near B, in B's frame (those inside B: `inside`), and B's near A, in B's
        // frame and in A's.
        thread_local std::vector<Vec3> nearA, inside, nearBinB, nearB;
        nearA.clear();
        inside.clear();
        // A block whose voxels' box, moved, misses the other part's grown box holds no point
        // that could be near it.
        for (const Block& k : A.blocks) {
            if (!boxesOverlap(transformedBox(k.box, aToB), B.grown)) continue;
            for (uint32_t n = k.begin; n < k.end; ++n) {
                const Vec3 q = aToB.apply(A.points[n]);
                if (!B.grown.contains(q)) continue;
                const uint8_t c = at(B, q);
                if (!c) continue;
                nearA.push_back(q);
                if (c == 2) inside.push_back(q);
            }
        }
        if (inside.empty()) return false;
        const RigidTransform bToA = aToB.inverse();
        nearB.clear();
        nearBinB.clear();
        for (const Block& k : B.blocks) {
            if (!boxesOverlap(transformedBox(k.box, bToA), A.grown)) continue;
            for (uint32_t n = k.begin; n < k.end; ++n) {
                const Vec3& p = B.points[n];
                const Vec3 q = bToA.apply(p);
                if (A.grown.contains(q) && at(A, q)) {
                    nearB.push_back(q);
                    nearBinB.push_back(p);
                }
            }
        }
        // The likeliest way apart first: from B's points near A towards A's near B.
        Vec3 ca(0.0), cb(0.0);
        for (const Vec3& q : nearA) ca += q;
        for (const Vec3& p : nearBinB) cb += p;
        ca = ca / double(nearA.size());
        cb = nearBinB.empty() ? ca : cb / double(nearBinB.size());
        const Vec3 guess = ca - cb;
        std::array<std::pair<double, int>, 26> order;
        for (size_t k = 0; k < shifts_.size(); ++k) order[k] = {-glm::dot(guess, shifts_[k]), int(k)};
        std::sort(order.begin(), order.end());
        const double h = B.lattice.h;
        const Vec3 o = bToA.apply(Vec3(0.0));
        // Shift k moves A by shifts_[k] * h in B's frame, so B by -dA[k] in A's frame.
        std::array<Vec3, 26> dA;
        for (size_t k = 0; k < shifts_.size(); ++k) dA[k] = bToA.apply(shifts_[k] * h) - o;
        // Whether one of the shifts parts the two parts' points.
        auto parted = [&] {
            for (const auto& [_, k] : order) {
                const Vec3 d = shifts_[size_t(k)] * h;
                bool apart = true;
                for (size_t i = 0; i < nearA.size() && apart; ++i)
                    apart = at(B, nearA[i] + d) != 2;
                if (!apart) continue;
                for (size_t i = 0; i < nearB.size() && apart; ++i)
                    apart = at(A, nearB[i] - dA[size_t(k)]) != 2;
                if (apart) return true;
            }
            return false;
        };
        if (parted()) return false;
        // No shift parts them as a whole. They collide where they penetrate deeper than a
        // voxel: around some point of A inside B, no shift parts the points within two voxels
        // (a part wedged between two walls of the other, inside one of them by a voxel, does
        // not; two sheets crossing do).
        // Testing each window point by point costs the points near the other part times 26 per
        // point inside, which is what a large contact (a face lying on a face) made of
        // planning. The same answer, faster: each point near the other part gets a mask of the
        // shifts it blocks (the same test as parted's: it lands inside the other part after
        // the shift); a window stays unparted when the masks of the points within it cover
        // every shift. The points go into cells as wide as a window, so that a window meets
        // at most 2 x 2 x 2 of them.
        thread_local std::vector<Vec3> where;     // B's frame: A's points near B, then B's near A
        thread_local std::vector<uint32_t> mask;  // bit k: the shift k lands the point inside the other part
        where.clear();
        mask.clear();
        for (const Vec3& q : nearA) {
            uint32_t m = 0;
            for (size_t k = 0; k < shifts_.size(); ++k)
                if (at(B, q + shifts_[k] * h) == 2) m |= 1u << k;
            if (m) where.push_back(q), mask.push_back(m);
        }
        for (size_t i = 0; i < nearB.size(); ++i) {
            uint32_t m = 0;
            for (size_t k = 0; k < shifts_.size(); ++k)
                if (at(A, nearB[i] - dA[k]) == 2) m |= 1u << k;
            if (m) where.push_back(nearBinB[i]), mask.push_back(m);
        }
        const uint32_t every = (1u << shifts_.size()) - 1;
        const double cell = 2.0 * kWindow * h;
        const Vec3 g0 = B.grown.min;
        std::array<int, 3> cells;
        for (int c = 0; c < 3; ++c) cells[size_t(c)] = std::max(1, int((B.grown.max[c] - g0[c]) / cell) + 1);
        auto cellOf = [&](const Vec3& p) {  // clamped, monotone in p
            std::array<int, 3> ijk;
            for (int c = 0; c < 3; ++c)
                ijk[size_t(c)] = std::clamp(int(std::floor((p[c] - g0[c]) / cell)), 0, cells[size_t(c)] - 1);
            return ijk;
        };
        auto flat = [&](const std::array<int, 3>& ijk) { return size_t(ijk[0]) + size_t(cells[0]) * (size_t(ijk[1]) + size_t(cells[1]) * size_t(ijk[2])); };
        // The points by cell, a counting sort: cellAt[i] is point i's cell, start[c] the first
        // of cell c's points in byCell.
        thread_local std::vector<uint32_t> cellAt, start, fill, byCell;
        start.assign(size_t(cells[0]) * size_t(cells[1]) * size_t(cells[2]) + 1, 0);
        cellAt.resize(where.size());
        for (size_t i = 0; i < where.size(); ++i) {
            cellAt[i] = uint32_t(flat(cellOf(where[i])));
            ++start[cellAt[i] + 1];
        }
        for (size_t c = 1; c < start.size(); ++c) start[c] += start[c - 1];
        fill.assign(start.begin(), start.end() - 1);
        byCell.resize(where.size());
        for (size_t i = 0; i < where.size(); ++i) byCell[fill[cellAt[i]]++] = uint32_t(i);
        for (const Vec3& c : inside) {
            Box3 window;
            window.extend(c - Vec3(kWindow * h));
            window.extend(c + Vec3(kWindow * h));
            const auto lo = cellOf(window.min), hi = cellOf(window.max);
            uint32_t blocked = 0;
            for (int z = lo[2]; z <= hi[2]; ++z)
                for (int y = lo[1]; y <= hi[1]; ++y)
                    for (int x = lo[0]; x <= hi[0]; ++x) {
                        const size_t f = flat({x, y, z});
                        for (uint32_t n = start[f]; n < start[f + 1]; ++n)
                            if (window.contains(where[byCell[n]])) blocked |= mask[byCell[n]];
                    }
            if (blocked == every) return true;
        }
        return false;
    }

private:
    struct Block {
        Box3 box;                   // of its voxels
        uint32_t begin, end;        // its points
    };
    struct Part {
        VoxelLattice lattice;       // one voxel wider than the part's voxels
        std::vector<uint8_t> code;  // 2 on the part, 1 next to it, 0 elsewhere
        std::vector<Vec3> points;   // voxel centres, by block
        std::vector<Block> blocks;  // kBlock^3 voxels of the lattice each, those holding points
        Box3 box, grown;            // of the voxels; grown by a voxel
    };
    static uint8_t at(const Part& p, const Vec3& q) {
        const Vec3 f = (q - p.lattice.origin) / p.lattice.h + Vec3(0.5);
        if (!(f.x >= 0 && f.y >= 0 && f.z >= 0)) return 0;
        const int i = int(f.x), j = int(f.y), k = int(f.z);
        if (i >= p.lattice.nx || j >= p.lattice.ny || k >= p.lattice.nz) return 0;
        return p.code[p.lattice.index(i, j, k)];
    }
    static constexpr double kWindow = 2.5;  // the local test's half width, voxels: the 5 x 5 x 5 voxels about a point
    static constexpr int kBlock = 8;        // voxels along a block's edge
    std::vector<Part> parts_;
    std::vector<Vec3> shifts_;  // the 26 lattice directions, unit length
};

}  // namespace

std::unique_ptr<CollisionChecker> makeVoxelChecker(const std::vector<Solid>& parts, int layers) {
    if (layers < 0) throw std::invalid_argument("makeVoxelChecker: layers must be 0 or more");
    return std::make_unique<PartSolidsChecker>(parts, layers);
}

std::unique_ptr<CollisionChecker> makeSeparationChecker(const std::vector<Solid>& parts) {
    return std::make_unique<SeparationChecker>(parts);
}

std::unique_ptr<CollisionChecker> makeEmbreeChecker(const std::vector<TriangleMesh>& meshes) {
    return std::make_unique<EmbreeChecker>(meshes);
}

std::unique_ptr<CollisionChecker> makeVoxelChecker(const Solid& source, const Labeling& labeling, int layers) {
    if (layers < 0) throw std::invalid_argument("makeVoxelChecker: layers must be 0 or more");
    return std::make_unique<VoxelChecker>(source, labeling, layers, false);
}

std::unique_ptr<CollisionChecker> makeNearContactChecker(const Solid& source, const Labeling& labeling) {
    return std::make_unique<VoxelChecker>(source, labeling, 0, true);
}

std::vector<std::pair<int, int>> collidingPairs(const CollisionChecker& c, const std::vector<RigidTransform>& pose,
                                                const std::vector<char>* moving) {
    const int n = int(c.parts());
    std::vector<std::pair<int, int>> pairs;
    for (int a = 0; a < n; ++a)
        for (int b = a + 1; b < n; ++b)
            if (!moving || (*moving)[size_t(a)] || (*moving)[size_t(b)]) pairs.emplace_back(a, b);
    std::vector<char> hit(pairs.size(), 0);
    tbb::parallel_for(size_t(0), pairs.size(), [&](size_t k) {
        hit[k] = c.collide(pairs[k].first, pose[size_t(pairs[k].first)], pairs[k].second, pose[size_t(pairs[k].second)]);
    });
    std::vector<std::pair<int, int>> r;
    for (size_t k = 0; k < pairs.size(); ++k)
        if (hit[k]) r.push_back(pairs[k]);
    return r;
}

}  // namespace transformable

namespace transformable {

std::vector<Solid> partSolids(const Solid& s, const Labeling& lab) {
    const std::vector<int16_t> select(lab.label.begin(), lab.label.end());
    std::vector<Solid> parts;
    for (size_t i = 0; i < lab.labels(); ++i) parts.push_back(selectVoxels(s, select, int16_t(i)));
    return parts;
}

PoseOverlap measurePoseOverlap(const std::vector<Solid>& parts, const std::vector<RigidTransform>& pose) {
    if (pose.size() != parts.size()) throw std::invalid_argument("measurePoseOverlap: one transform per part");
    const size_t n = parts.size();
    const uint16_t half = uint16_t((kFullOccupancy + 1) / 2);
    // Depth below each part's surface at its voxels: the distance to the nearest voxel centre
    // less than half inside, less half a voxel (so an outer voxel is half a voxel deep).
    std::vector<std::vector<float>> depth(n);
    tbb::parallel_for(size_t(0), n, [&](size_t b) {
        const Solid& s = parts[b];
        const VoxelLattice& l = s.lattice;
        std::vector<float> f(l.count(), 0.0f);
        for (size_t v = 0; v < s.size(); ++v)
            if (s.weight[v] >= half) f[s.voxel[v]] = internal::kFarSquared;
        internal::squaredDistanceTransform(f, l.nx, l.ny, l.nz);
        for (float& x : f) x = x > 0.0f ? std::sqrt(x) - 0.5f : 0.0f;
        depth[b] = std::move(f);
    });
    struct Row {
        size_t inside = 0, all = 0, pairs = 0;
        float deepest = 0.0f;
    };
    std::vector<Row> rows(n);
    tbb::parallel_for(size_t(0), n, [&](size_t a) {
        const Solid& A = parts[a];
        Row& r = rows[a];
        std::vector<RigidTransform> toB(n);
        for (size_t b = 0; b < n; ++b) toB[b] = pose[a].then(pose[b].inverse());
        std::vector<char> hit(n, 0);
        for (size_t v = 0; v < A.size(); ++v) {
            if (A.weight[v] < half) continue;
            ++r.all;
            const Vec3 x(A.x[v], A.y[v], A.z[v]);
            bool in = false;
            for (size_t b = 0; b < n; ++b) {
                if (b == a || parts[b].size() == 0) continue;
                const Vec3 y = toB[b].apply(x);
                if (!parts[b].bounds.contains(y)) continue;
                const long long idx = internal::voxelAt(parts[b].lattice, y.x, y.y, y.z);
                if (idx < 0 || parts[b].occupancy[size_t(idx)] < half) continue;
                in = true;
                hit[b] = 1;
                r.deepest = std::max(r.deepest, depth[b][size_t(idx)]);
            }
            r.inside += in;
        }
        for (size_t b = a + 1; b < n; ++b) r.pairs += hit[b];
    });
    PoseOverlap o;
    size_t inside = 0, all = 0;
    for (const Row& r : rows) {
        inside += r.inside;
        all += r.all;
        o.overlappingPairs += r.pairs;
        o.maxPenetrationVoxels = std::max(o.maxPenetrationVoxels, double(r.deepest));
    }
    o.overlapFraction = all ? 0.5 * double(inside) / double(all) : 0.0;
    if (o.overlappingPairs) {
        const SeparationChecker separation(parts);
        for (size_t a = 0; a < n; ++a)
            for (size_t b = a + 1; b < n; ++b)
                o.inseparablePairs += separation.collide(int(a), pose[a], int(b), pose[b]);
    }
    return o;
}

}  // namespace transformable
