#include "transformable/Mesh.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <unordered_map>

namespace transformable {

Box3 TriangleMesh::bounds() const {
    Box3 b;
    for (const auto& t : triangles)
        for (uint32_t i : t) b.extend(vertices[i]);
    return b;
}

void TriangleMesh::transform(const Affine& a) {
    for (auto& v : vertices) v = a.apply(v);
}

void TriangleMesh::append(const TriangleMesh& other) {
    const auto base = static_cast<uint32_t>(vertices.size());
    vertices.insert(vertices.end(), other.vertices.begin(), other.vertices.end());
    for (const auto& t : other.triangles) triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
}

Affine Affine::then(const Affine& next) const {
    Affine r;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) {
            double s = 0.0;
            for (int k = 0; k < 3; ++k) s += next.linear[i][k] * linear[k][j];
            r.linear[i][j] = s;
        }
    r.translation = next.apply(translation);
    return r;
}

Affine Affine::scaling(double s, const Vec3& c) {
    Affine a;
    a.linear = {{{s, 0, 0}, {0, s, 0}, {0, 0, s}}};
    a.translation = c - s * c;
    return a;
}

Affine Affine::translationBy(const Vec3& t) {
    Affine a;
    a.translation = t;
    return a;
}

Affine Affine::rotationXYZDeg(const Vec3& deg, const Vec3& c) {
    const double k = std::acos(-1.0) / 180.0;
    const double cx = std::cos(deg.x * k), sx = std::sin(deg.x * k);
    const double cy = std::cos(deg.y * k), sy = std::sin(deg.y * k);
    const double cz = std::cos(deg.z * k), sz = std::sin(deg.z * k);
    Affine rx, ry, rz;
    rx.linear = {{{1, 0, 0}, {0, cx, -sx}, {0, sx, cx}}};
    ry.linear = {{{cy, 0, sy}, {0, 1, 0}, {-sy, 0, cy}}};
    rz.linear = {{{cz, -sz, 0}, {sz, cz, 0}, {0, 0, 1}}};
    return translationBy(-c).then(rx).then(ry).then(rz).then(translationBy(c));
}

namespace {

struct UnionFind {
    std::vector<uint32_t> parent;
    explicit UnionFind(size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
    uint32_t find(uint32_t x) {
        while (parent[x] != x) x = parent[x] = parent[parent[x]];
        return x;
    }
    void unite(uint32_t a, uint32_t b) { parent[find(a)] = find(b); }
};

}  // namespace

double signedVolume(const TriangleMesh& mesh) {
    double v = 0.0;
    for (const auto& t : mesh.triangles)
        v += glm::dot(mesh.vertices[t[0]], glm::cross(mesh.vertices[t[1]], mesh.vertices[t[2]]));
    return v / 6.0;
}

MeshDiagnostics diagnose(const TriangleMesh& mesh) {
    MeshDiagnostics d;
    d.signedVolume = signedVolume(mesh);
    d.vertices = mesh.vertices.size();
    d.triangles = mesh.triangles.size();
    d.bounds = mesh.bounds();

    // Undirected edge -> (uses, sum of directions): +1 when a triangle walks it low->high.
    struct EdgeUse {
        uint32_t count = 0;
        int direction = 0;
        uint32_t firstTriangle = 0;
    };
    std::unordered_map<uint64_t, EdgeUse> edges;
    edges.reserve(mesh.triangles.size() * 2);
    UnionFind shells(mesh.triangles.size());
    std::vector<char> used(mesh.vertices.size(), 0);

    for (size_t ti = 0; ti < mesh.triangles.size(); ++ti) {
        const auto& t = mesh.triangles[ti];
        const Vec3 &a = mesh.vertices[t[0]], &b = mesh.vertices[t[1]], &c = mesh.vertices[t[2]];
        const Vec3 cr = glm::cross(b - a, c - a);
        const double area2 = glm::length(cr);
        if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2] || !(area2 > 0.0)) {
            ++d.degenerateTriangles;
        }
        d.area += 0.5 * area2;
        for (uint32_t v : t) used[v] = 1;
        for (int k = 0; k < 3; ++k) {
            uint32_t u = t[k], v = t[(k + 1) % 3];
            if (u == v) continue;
            const int dir = u < v ? 1 : -1;
            if (u > v) std::swap(u, v);
            auto& e = edges[(uint64_t(u) << 32) | v];
            if (e.count == 0) e.firstTriangle = uint32_t(ti);
            else shells.unite(uint32_t(ti), e.firstTriangle);
            ++e.count;
            e.direction += dir;
        }
    }
    for (const auto& kv : edges) {
        const EdgeUse& e = kv.second;
        if (e.count == 1) ++d.boundaryEdges;
        else if (e.count > 2) ++d.nonManifoldEdges;
        else if (e.direction != 0) ++d.inconsistentEdges;
    }
    std::vector<char> isRoot(mesh.triangles.size(), 0);
    for (size_t ti = 0; ti < mesh.triangles.size(); ++ti) isRoot[shells.find(uint32_t(ti))] = 1;
    d.shells = size_t(std::count(isRoot.begin(), isRoot.end(), 1));
    d.closed = d.triangles > 0 && d.boundaryEdges == 0 && d.nonManifoldEdges == 0;
    d.consistentlyOriented = d.inconsistentEdges == 0;
    return d;
}

}  // namespace transformable
