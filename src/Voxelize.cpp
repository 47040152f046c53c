#include "transformable/Voxelize.h"

#include "transformable/Error.h"

#include <openvdb/openvdb.h>
#include <openvdb/tools/MeshToVolume.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <mutex>
#include <queue>
#include <unordered_map>

namespace transformable {

const char* toString(InsideTest t) {
    switch (t) {
        case InsideTest::Winding: return "winding";
        case InsideTest::ParityVote: return "parity-vote";
        default: return "auto";
    }
}

Box3 VoxelLattice::bounds() const {
    Box3 b;
    b.extend(origin - Vec3(0.5 * h));
    b.extend(origin + h * Vec3(nx - 0.5, ny - 0.5, nz - 0.5));
    return b;
}

VoxelLattice VoxelLattice::covering(const Box3& box, double h, int pad) {
    VoxelLattice l;
    l.h = h;
    const Vec3 size = box.size();
    l.nx = int(std::ceil(size.x / h - 1e-9)) + 2 * pad;
    l.ny = int(std::ceil(size.y / h - 1e-9)) + 2 * pad;
    l.nz = int(std::ceil(size.z / h - 1e-9)) + 2 * pad;
    l.nx = std::max(l.nx, 1);
    l.ny = std::max(l.ny, 1);
    l.nz = std::max(l.nz, 1);
    l.origin = box.min + h * Vec3(0.5 - pad);
    return l;
}

float Solid::occupancyAt(const Vec3& p) const {
    const Vec3 q = (p - lattice.origin) / lattice.h;
    const int i = int(std::floor(q.x + 0.5)), j = int(std::floor(q.y + 0.5)), k = int(std::floor(q.z + 0.5));
    if (i < 0 || j < 0 || k < 0 || i >= lattice.nx || j >= lattice.ny || k >= lattice.nz) return 0.0f;
    return float(occupancy[lattice.index(i, j, k)]) / float(kFullOccupancy);
}

VoxelizeResult voxelizeLike(const TriangleMesh& mesh, const Solid& like, const std::string& name) {
    VoxelizeOptions o;
    o.voxelSize = like.lattice.h;
    o.alignToGiven = true;
    o.alignTo = like.lattice.origin;
    return voxelize(mesh, o, name);
}

double voxelSizeFor(const Box3& box, long long resolution) {
    const Vec3 s = box.size();
    return std::max({s.x, s.y, s.z}) / double(resolution);
}

namespace internal {

size_t orientShells(TriangleMesh& mesh) {
    const size_t nt = mesh.triangles.size();
    // Undirected edge -> the triangles using it.
    std::unordered_map<uint64_t, std::vector<uint32_t>> edges;
    edges.reserve(nt * 2);
    auto key = [](uint32_t a, uint32_t b) { return a < b ? (uint64_t(a) << 32 | b) : (uint64_t(b) << 32 | a); };
    for (uint32_t t = 0; t < nt; ++t)
        for (int k = 0; k < 3; ++k) edges[key(mesh.triangles[t][k], mesh.triangles[t][(k + 1) % 3])].push_back(t);
    auto hasDirected = [&](uint32_t t, uint32_t a, uint32_t b) {
        const auto& tri = mesh.triangles[t];
        for (int k = 0; k < 3; ++k)
            if (tri[k] == a && tri[(k + 1) % 3] == b) return true;
        return false;
    };
    std::vector<int> shell(nt, -1);
    size_t flipped = 0;
    int shells = 0;
    for (uint32_t seed = 0; seed < nt; ++seed) {
        if (shell[seed] >= 0) continue;
        // Flood the shell, flipping neighbours to agree with the triangle they were reached from.
        std::vector<uint32_t> members;
        bool manifold = true;
        std::queue<uint32_t> q;
        q.push(seed);
        shell[seed] = shells;
        std::unordered_map<uint32_t, char> flips;
        while (!q.empty()) {
            const uint32_t t = q.front();
            q.pop();
            members.push_back(t);
            const auto tri = mesh.triangles[t];
            for (int k = 0; k < 3; ++k) {
                const uint32_t a = tri[k], b = tri[(k + 1) % 3];
                const auto& users = edges[key(a, b)];
                if (users.size() != 2) {
                    manifold = false;
                    continue;
                }
                const uint32_t n = users[0] == t ? users[1] : users[0];
                if (shell[n] >= 0) continue;
                shell[n] = shells;
                // Consistent neighbours walk the shared edge the other way (b -> a).
                if (hasDirected(n, a, b)) {
                    std::swap(mesh.triangles[n][1], mesh.triangles[n][2]);
                    flips[n] = 1;
                }
                q.push(n);
            }
        }
        ++shells;
        if (!manifold) {
            for (const auto& f : flips) std::swap(mesh.triangles[f.first][1], mesh.triangles[f.first][2]);
            continue;
        }
        double vol = 0.0;
        for (uint32_t t : members) {
            const auto& tri = mesh.triangles[t];
            vol += glm::dot(mesh.vertices[tri[0]], glm::cross(mesh.vertices[tri[1]], mesh.vertices[tri[2]]));
        }
        if (vol < 0.0) {
            for (uint32_t t : members) std::swap(mesh.triangles[t][1], mesh.triangles[t][2]);
            flipped += members.size() - flips.size();
        } else {
            flipped += flips.size();
        }
    }
    return flipped;
}

}  // namespace internal

namespace {

// Ray crossings along scanlines parallel to `axis` through every voxel centre. With
// `winding`, the result per voxel is the winding number (signed crossings before the
// centre); otherwise the crossing count's parity.
std::vector<int16_t> scanlineCrossings(const TriangleMesh& mesh, const VoxelLattice& l, int axis, bool winding) {
    const int u = (axis + 1) % 3, v = (axis + 2) % 3;
    const std::array<int, 3> n{l.nx, l.ny, l.nz};
    const std::array<double, 3> o{l.origin.x, l.origin.y, l.origin.z};
    const double h = l.h;
    // Tiny offsets keep rays off the vertices and edges of meshes with "round" coordinates.
    const double eu = h * 1.2345678e-6, ev = h * 2.3456789e-6;

    std::vector<std::vector<uint32_t>> buckets(static_cast<size_t>(n[u]));
    struct Range {
        int u0, u1, v0, v1;
    };
    std::vector<Range> ranges(mesh.triangles.size(), Range{1, 0, 1, 0});
    for (size_t t = 0; t < mesh.triangles.size(); ++t) {
        const auto& tri = mesh.triangles[t];
        double umin = 1e300, umax = -1e300, vmin = 1e300, vmax = -1e300;
        for (uint32_t idx : tri) {
            const Vec3& p = mesh.vertices[idx];
            umin = std::min(umin, p[u]);
            umax = std::max(umax, p[u]);
            vmin = std::min(vmin, p[v]);
            vmax = std::max(vmax, p[v]);
        }
        Range r;
        r.u0 = std::max(0, int(std::ceil((umin - o[u] - eu) / h)));
        r.u1 = std::min(n[u] - 1, int(std::floor((umax - o[u] - eu) / h)));
        r.v0 = std::max(0, int(std::ceil((vmin - o[v] - ev) / h)));
        r.v1 = std::min(n[v] - 1, int(std::floor((vmax - o[v] - ev) / h)));
        ranges[t] = r;
        for (int j = r.u0; j <= r.u1; ++j) buckets[size_t(j)].push_back(uint32_t(t));
    }

    std::vector<int16_t> out(l.count(), 0);
    const int nu = n[size_t(u)];
    tbb::parallel_for(tbb::blocked_range<int>(0, nu), [&, u, v, axis, n, o, h, eu, ev](const tbb::blocked_range<int>& range) {
        std::vector<std::vector<std::pair<double, int>>> rows(static_cast<size_t>(n[v]));
        for (int j = range.begin(); j != range.end(); ++j) {
            for (auto& r : rows) r.clear();
            const double pu = o[u] + h * j + eu;
            for (uint32_t t : buckets[size_t(j)]) {
                const auto& tri = mesh.triangles[t];
                const Vec3 &A = mesh.vertices[tri[0]], &B = mesh.vertices[tri[1]], &C = mesh.vertices[tri[2]];
                const double P[3][2] = {{A[u], A[v]}, {B[u], B[v]}, {C[u], C[v]}};
                // Signed 2D area; zero for triangles parallel to the rays.
                const double area = (P[1][0] - P[0][0]) * (P[2][1] - P[0][1]) - (P[1][1] - P[0][1]) * (P[2][0] - P[0][0]);
                if (area == 0.0) continue;
                const Range& r = ranges[t];
                for (int k = r.v0; k <= r.v1; ++k) {
                    const double pv = o[v] + h * k + ev;
                    bool inside = true;
                    for (int e = 0; e < 3 && inside; ++e) {
                        // Edge function with canonically ordered endpoints, so that the two
                        // triangles sharing an edge see exactly opposite values.
                        const double* a = P[e];
                        const double* b = P[(e + 1) % 3];
                        const double* c = P[(e + 2) % 3];
                        const bool swap = a[0] > b[0] || (a[0] == b[0] && a[1] > b[1]);
                        const double* lo = swap ? b : a;
                        const double* hi = swap ? a : b;
                        const double ep = (hi[0] - lo[0]) * (pv - lo[1]) - (hi[1] - lo[1]) * (pu - lo[0]);
                        const double ec = (hi[0] - lo[0]) * (c[1] - lo[1]) - (hi[1] - lo[1]) * (c[0] - lo[0]);
                        // Inside this edge when on the third vertex's side; on the edge itself
                        // only for the triangle on the canonical left.
                        inside = ep == 0.0 ? ec > 0.0 : (ep > 0.0) == (ec > 0.0);
                    }
                    if (!inside) continue;
                    const Vec3 N = glm::cross(B - A, C - A);
                    const double at = A[axis] - (N[u] * (pu - A[u]) + N[v] * (pv - A[v])) / N[axis];
                    rows[size_t(k)].emplace_back(at, N[axis] < 0.0 ? 1 : -1);
                }
            }
            for (int k = 0; k < n[v]; ++k) {
                auto& row = rows[size_t(k)];
                if (row.empty()) continue;
                std::sort(row.begin(), row.end());
                size_t next = 0;
                int w = 0;
                for (int i = 0; i < n[axis]; ++i) {
                    const double c = o[axis] + h * i;
                    while (next < row.size() && row[next].first < c) w += winding ? row[next++].second : (next++, 1);
                    int idx[3];
                    idx[axis] = i;
                    idx[u] = j;
                    idx[v] = k;
                    out[l.index(idx[0], idx[1], idx[2])] = int16_t(winding ? w : (w & 1));
                }
            }
        }
    });
    return out;
}

// Fails unless the mesh has triangles, all of its vertices finite.
void checkMesh(const TriangleMesh& input, const std::string& name) {
    if (input.triangles.empty()) throw InputError(name, "mesh has no triangles");
    for (const auto& p : input.vertices)
        if (!isFinite(p)) throw InputError(name, "mesh has NaN or infinite vertex coordinates");
}

// The lattice over the domain at the voxel size the options give (by default both from the
// mesh's box), in phase with alignTo when asked; fails when it would be too large.
VoxelLattice latticeFor(const TriangleMesh& input, const VoxelizeOptions& o, const std::string& name) {
    const Box3 meshBox = input.bounds();
    const Box3 reference = o.reference.empty() ? meshBox : o.reference;
    const Box3 domain = o.domain.empty() ? meshBox : o.domain;
    if (o.voxelSize <= 0.0 && (o.resolution < 1 || o.resolution > 100000))
        throw InputError(name, "resolution " + std::to_string(o.resolution) + " is out of range");
    const double h = o.voxelSize > 0.0 ? o.voxelSize : voxelSizeFor(reference, o.resolution);
    if (!(h > 0.0) || !std::isfinite(h)) throw InputError(name, "mesh has no extent to voxelize (a point or a line)");
    const Vec3 ds = domain.size() / h;
    const double estimate = (ds.x + 2.0 * o.padding + 1) * (ds.y + 2.0 * o.padding + 1) * (ds.z + 2.0 * o.padding + 1);
    if (!(estimate <= double(o.maxVoxels)))
        throw InputError(name, "the lattice would have " + std::to_string((long long)estimate) +
                                   " voxels, more than the limit of " + std::to_string(o.maxVoxels));
    VoxelLattice l = VoxelLattice::covering(domain, h, o.padding);
    if (o.alignToGiven) {
        // Shift the origin down onto the phase of the other lattice (one more voxel each way).
        const Vec3 shift = glm::fract((l.origin - o.alignTo) / h) * h;
        l.origin -= shift;
        l.nx += 1;
        l.ny += 1;
        l.nz += 1;
    }
    if (l.count() > o.maxVoxels)  // the estimate above rounds; this is the lattice itself
        throw InputError(name, "the lattice would have " + std::to_string(l.count()) + " voxels, more than the limit of " +
                                   std::to_string(o.maxVoxels));
    return l;
}

// Per voxel of l, whether its centre is inside the mesh by `test`; Winding first repairs
// the orientation of a copy, its figures into r.
std::vector<uint8_t> insideVoxels(const TriangleMesh& input, const VoxelLattice& l, InsideTest test, VoxelizeResult& r) {
    std::vector<uint8_t> inside(l.count(), 0);
    if (test == InsideTest::Winding) {
        TriangleMesh mesh = input;
        r.reorientedTriangles = internal::orientShells(mesh);
        r.shellVolumeSum = diagnose(mesh).signedVolume;
        const std::vector<int16_t> w = scanlineCrossings(mesh, l, 0, true);
        for (size_t i = 0; i < w.size(); ++i) inside[i] = w[i] != 0;
    } else {
        const std::vector<int16_t> a = scanlineCrossings(input, l, 0, false);
        const std::vector<int16_t> b = scanlineCrossings(input, l, 1, false);
        const std::vector<int16_t> c = scanlineCrossings(input, l, 2, false);
        for (size_t i = 0; i < a.size(); ++i) inside[i] = (a[i] + b[i] + c[i]) >= 2;
    }
    return inside;
}

// Distance to the surface near it, from OpenVDB, on the voxels of l.
openvdb::FloatGrid::Ptr surfaceDistance(const TriangleMesh& input, const VoxelLattice& l) {
    const double h = l.h;
    openvdb::initialize();
    std::vector<openvdb::Vec3s> points;
    points.reserve(input.vertices.size());
    for (const auto& p : input.vertices) points.emplace_back(float(p.x), float(p.y), float(p.z));
    std::vector<openvdb::Vec3I> tris;
    tris.reserve(input.triangles.size());
    for (const auto& t : input.triangles) tris.emplace_back(t[0], t[1], t[2]);
    auto xform = openvdb::math::Transform::createLinearTransform(h);
    xform->postTranslate(openvdb::Vec3d(l.origin.x, l.origin.y, l.origin.z));
    return openvdb::tools::meshToUnsignedDistanceField<openvdb::FloatGrid>(*xform, points, tris,
                                                                            std::vector<openvdb::Vec4I>(), 2.0f);
}

// Occupancy: 1 deep inside, 0 far outside, 0.5 -+ d/h in voxels at the boundary
// (those with a 6-neighbour on the other side).
void fillOccupancy(Solid& s, const std::vector<uint8_t>& inside, const openvdb::FloatGrid& udf) {
    const VoxelLattice& l = s.lattice;
    const double h = l.h;
    s.occupancy.assign(l.count(), 0);
    tbb::parallel_for(tbb::blocked_range<int>(0, l.nz), [&](const tbb::blocked_range<int>& range) {
        auto acc = udf.getConstAccessor();
        for (int k = range.begin(); k != range.end(); ++k)
            for (int j = 0; j < l.ny; ++j)
                for (int i = 0; i < l.nx; ++i) {
                    const size_t idx = l.index(i, j, k);
                    const bool in = inside[idx] != 0;
                    bool boundary = false;
                    const int nb[6][3] = {{i - 1, j, k}, {i + 1, j, k}, {i, j - 1, k}, {i, j + 1, k}, {i, j, k - 1}, {i, j, k + 1}};
                    for (const auto& c : nb) {
                        if (c[0] < 0 || c[1] < 0 || c[2] < 0 || c[0] >= l.nx || c[1] >= l.ny || c[2] >= l.nz) continue;
                        if ((inside[l.index(c[0], c[1], c[2])] != 0) != in) {
                            boundary = true;
                            break;
                        }
                    }
                    double occ = in ? 1.0 : 0.0;
                    if (boundary) {
                        const double d = double(acc.getValue(openvdb::Coord(i, j, k))) / h;
                        occ = std::clamp(in ? 0.5 + d : 0.5 - d, 0.0, 1.0);
                    }
                    s.occupancy[idx] = uint16_t(std::lround(occ * kFullOccupancy));
                }
    });
}

// The occupied voxels as the solid's points, in lattice order, with their weights, bounds
// and weight sum; and the count of voxels inside.
void collectVoxels(Solid& s, const std::vector<uint8_t>& inside) {
    const VoxelLattice& l = s.lattice;
    const double h = l.h;
    for (int k = 0; k < l.nz; ++k)
        for (int j = 0; j < l.ny; ++j)
            for (int i = 0; i < l.nx; ++i) {
                const size_t idx = l.index(i, j, k);
                if (inside[idx]) ++s.interiorVoxels;
                const uint16_t w = s.occupancy[idx];
                if (!w) continue;
                const Vec3 c = l.centre(i, j, k);
                s.x.push_back(float(c.x));
                s.y.push_back(float(c.y));
                s.z.push_back(float(c.z));
                s.weight.push_back(w);
                s.voxel.push_back(uint32_t(idx));
                s.bounds.extend(Vec3(s.x.back(), s.y.back(), s.z.back()) - Vec3(0.5 * h));
                s.bounds.extend(Vec3(s.x.back(), s.y.back(), s.z.back()) + Vec3(0.5 * h));
                s.weightSum += w;
            }
}

}  // namespace

VoxelizeResult voxelize(const TriangleMesh& input, const VoxelizeOptions& o, const std::string& name) {
    const auto start = std::chrono::steady_clock::now();
    VoxelizeResult r;
    r.diagnostics = diagnose(input);
    checkMesh(input, name);
    Solid& s = r.solid;
    s.lattice = latticeFor(input, o, name);
    const VoxelLattice& l = s.lattice;
    const double h = l.h;

    // Inside test.
    InsideTest test = o.insideTest;
    if (test == InsideTest::Auto) test = r.diagnostics.closed ? InsideTest::Winding : InsideTest::ParityVote;
    const std::vector<uint8_t> inside = insideVoxels(input, l, test, r);
    s.insideTest = test;

    const openvdb::FloatGrid::Ptr udf = surfaceDistance(input, l);
    fillOccupancy(s, inside, *udf);
    collectVoxels(s, inside);
    if (s.interiorVoxels == 0)
        throw InputError(name, "mesh encloses no volume at voxel size " + std::to_string(h) +
                                   " (an open surface, a single plane, or thinner than a voxel)");
    // Overlap beyond what the voxel surface layer can explain.
    r.overlappingShells = test == InsideTest::Winding && r.diagnostics.shells > 1 &&
                          r.shellVolumeSum > s.volume() * 1.005 + 0.5 * r.diagnostics.area * h * 0.1;
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return r;
}

}  // namespace transformable
