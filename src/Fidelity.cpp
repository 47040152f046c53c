// Fidelity.cpp: surface samples against the surface the parts are cut from (Fidelity.h).
#include "transformable/Fidelity.h"

#include "transformable/ExtractParts.h"

#include "EmbreeScene.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <vector>

namespace transformable {

namespace {

// Squared distance from p to the triangle (a, b, c): the closest point by its Voronoi region
// of vertices, edges and face (Ericson, Real-Time Collision Detection, 5.1.5).
double triangleDistance2(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
    const Vec3 ab = b - a, ac = c - a, ap = p - a;
    const double d1 = glm::dot(ab, ap), d2 = glm::dot(ac, ap);
    auto at = [&](const Vec3& q) { return glm::dot(p - q, p - q); };
    if (d1 <= 0.0 && d2 <= 0.0) return at(a);
    const Vec3 bp = p - b;
    const double d3 = glm::dot(ab, bp), d4 = glm::dot(ac, bp);
    if (d3 >= 0.0 && d4 <= d3) return at(b);
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) return at(a + ab * (d1 / (d1 - d3)));
    const Vec3 cp = p - c;
    const double d5 = glm::dot(ab, cp), d6 = glm::dot(ac, cp);
    if (d6 >= 0.0 && d5 <= d6) return at(c);
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) return at(a + ac * (d2 / (d2 - d6)));
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) return at(b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6))));
    const double denom = 1.0 / (va + vb + vc);
    return at(a + ab * (vb * denom) + ac * (vc * denom));
}

struct QueryData {
    const TriangleMesh* mesh;
    Vec3 p;
    double best2;
};

bool closestTriangle(RTCPointQueryFunctionArguments* args) {
    auto* q = static_cast<QueryData*>(args->userPtr);
    const auto& t = q->mesh->triangles[args->primID];
    const auto& v = q->mesh->vertices;
    const double d2 = triangleDistance2(q->p, v[t[0]], v[t[1]], v[t[2]]);
    if (d2 < q->best2) {
        q->best2 = d2;
        args->query->radius = float(std::sqrt(d2));
        return true;
    }
    return false;
}

// The distance to the first hit along `dir` from `org`, beyond `tnear` and up to `tfar`
// (infinity without a hit).
float rayHit(RTCScene scene, const Vec3& org, const Vec3& dir, float tnear, float tfar) {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    RTCRayHit rh;
    rh.ray.org_x = float(org.x);
    rh.ray.org_y = float(org.y);
    rh.ray.org_z = float(org.z);
    rh.ray.dir_x = float(dir.x);
    rh.ray.dir_y = float(dir.y);
    rh.ray.dir_z = float(dir.z);
    rh.ray.tnear = tnear;
    rh.ray.tfar = tfar;
    rh.ray.mask = 0xFFFFFFFFu;
    rh.ray.time = 0.0f;
    rh.ray.flags = 0;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(scene, &ctx, &rh);
    return rh.hit.geomID == RTC_INVALID_GEOMETRY_ID ? std::numeric_limits<float>::infinity() : rh.ray.tfar;
}

// Subdivisions per triangle edge so that the samples number about options.samplesPerVoxelArea
// per h^2 of area, and no more than options.maxSamples in all.
std::vector<int> subdivisions(const TriangleMesh& mesh, const std::vector<double>& areas, double h,
                              const FidelityOptions& o) {
    double spacing = h / std::sqrt(std::max(o.samplesPerVoxelArea, 1e-6));
    std::vector<int> m(mesh.triangles.size(), 1);
    for (int attempt = 0; attempt < 8; ++attempt) {
        size_t total = 0;
        for (size_t t = 0; t < m.size(); ++t) {
            const double edge = std::sqrt(2.0 * areas[t]) / spacing;  // a right triangle's leg
            m[t] = int(std::clamp(std::ceil(edge), 1.0, 4096.0));
            total += size_t(m[t]) * size_t(m[t]);
        }
        if (total <= std::max(o.maxSamples, mesh.triangles.size())) break;
        spacing *= std::sqrt(double(total) / double(o.maxSamples)) * 1.05;
    }
    return m;
}

// Per triangle of the mesh, its area and unit normal (zero for a degenerate triangle).
void triangleAreas(const TriangleMesh& mesh, std::vector<double>& areas, std::vector<Vec3>& normals) {
    areas.resize(mesh.triangles.size());
    normals.resize(mesh.triangles.size());
    for (size_t t = 0; t < mesh.triangles.size(); ++t) {
        const auto& tri = mesh.triangles[t];
        const Vec3 n = glm::cross(mesh.vertices[tri[1]] - mesh.vertices[tri[0]], mesh.vertices[tri[2]] - mesh.vertices[tri[0]]);
        const double len = glm::length(n);
        areas[t] = 0.5 * len;
        normals[t] = len > 0.0 ? n / len : Vec3(0.0);
    }
}

// Per triangle: the area-weighted sums, combined in triangle order afterwards.
struct TriangleSums {
    double distance = 0.0, lost = 0.0, thin = 0.0, thinLost = 0.0, hidden = 0.0, shown = 0.0;
    float maxDistance = 0.0f;
};

// What a surface sample is measured against: the solid and its surface (kept, in
// keptScene), the mesh (in meshScene) with its triangle normals, and the thresholds.
struct SampleContext {
    const Solid& solid;
    const TriangleMesh& kept;
    RTCScene keptScene, meshScene;
    const std::vector<Vec3>& normals;
    bool closed;  // the mesh: thickness is then measured inward only
    double h;
    float far, lost, thinT, tnear;
};

// The sample p of triangle t, of weight w, into s: its distance to the kept surface (or
// hidden deep inside the solid), and whether the mesh is thin there.
void measureSample(const SampleContext& x, size_t t, const Vec3& p, double w, TriangleSums& s) {
    float d = x.far;
    if (!x.kept.triangles.empty()) {
        RTCPointQuery q;
        q.x = float(p.x);
        q.y = float(p.y);
        q.z = float(p.z);
        q.time = 0.0f;
        q.radius = std::numeric_limits<float>::infinity();
        QueryData data{&x.kept, p, std::numeric_limits<double>::infinity()};
        RTCPointQueryContext ctx;
        rtcInitPointQueryContext(&ctx);
        rtcPointQuery(x.keptScene, &q, &ctx, closestTriangle, &data);
        d = float(std::sqrt(data.best2) / x.h);
    }
    bool isLost = false;
    if (d > x.lost && x.solid.occupancyAt(p) >= 0.5f) {
        s.hidden += w;  // deep inside the solid: a shell inside another one
    } else {
        isLost = d > x.lost;
        s.shown += w;
        s.distance += w * d;
        s.maxDistance = std::max(s.maxDistance, d);
        if (d > x.lost) s.lost += w;
    }
    const Vec3& nn = x.normals[t];
    if (nn == Vec3(0.0)) return;
    float thickness = rayHit(x.meshScene, p, -nn, x.tnear, x.thinT);
    if (!x.closed) thickness = std::min(thickness, rayHit(x.meshScene, p, nn, x.tnear, x.thinT));
    if (thickness < x.thinT) {
        s.thin += w;
        if (isLost) s.thinLost += w;
    }
}

// Triangle t's sums over its samples: n subdivisions per edge, two samples per cell of
// the subdivision (one in the last cell of each row), each weighing area / n^2.
TriangleSums sampleTriangle(const SampleContext& x, const TriangleMesh& mesh, size_t t, int n, double area) {
    const auto& tri = mesh.triangles[t];
    const Vec3 a = mesh.vertices[tri[0]], b = mesh.vertices[tri[1]], c = mesh.vertices[tri[2]];
    const double w = area / double(n * n);
    TriangleSums s;
    auto sample = [&](double u, double v) {  // barycentric weights of b and c
        const Vec3 p = a + u * (b - a) + v * (c - a);
        measureSample(x, t, p, w, s);
    };
    for (int i = 0; i < n; ++i)
        for (int j = 0; i + j < n; ++j) {
            sample((i + 1.0 / 3.0) / n, (j + 1.0 / 3.0) / n);
            if (i + j + 1 < n) sample((i + 2.0 / 3.0) / n, (j + 2.0 / 3.0) / n);
        }
    return s;
}

// The figures of r from the per-triangle sums, added up in triangle order.
void combineSums(const std::vector<TriangleSums>& sums, const std::vector<double>& areas, const std::vector<int>& m,
                 FidelityResult& r) {
    double area = 0.0, shown = 0.0, distance = 0.0, lostArea = 0.0, thin = 0.0, thinLost = 0.0, hidden = 0.0;
    for (size_t t = 0; t < sums.size(); ++t) {
        area += areas[t];
        distance += sums[t].distance;
        lostArea += sums[t].lost;
        hidden += sums[t].hidden;
        shown += sums[t].shown;
        thin += sums[t].thin;
        thinLost += sums[t].thinLost;
        r.maxDistanceVoxels = std::max(r.maxDistanceVoxels, double(sums[t].maxDistance));
        r.samples += size_t(m[t]) * size_t(m[t]);
    }
    r.area = area;
    if (area > 0.0) {
        r.meanDistanceVoxels = shown > 0.0 ? distance / shown : 0.0;
        r.hiddenFraction = hidden / area;
        r.areaLostFraction = lostArea / area;
        r.thinFeatureFraction = thin / area;
        r.thinLostFraction = thinLost / area;
    }
}

}  // namespace

FidelityResult measureFidelity(const TriangleMesh& input, const Solid& solid, const FidelityOptions& o) {
    const auto start = std::chrono::steady_clock::now();
    FidelityResult r;
    const double h = solid.lattice.h;
    r.voxelSize = h;
    if (input.triangles.empty() || !(h > 0.0)) return r;

    // Outward normals for a closed mesh (the thickness is measured inward), as given otherwise.
    const MeshDiagnostics diag = diagnose(input);
    TriangleMesh mesh = input;
    if (diag.closed) internal::orientShells(mesh);

    std::vector<double> areas;
    std::vector<Vec3> normals;
    triangleAreas(mesh, areas, normals);
    const std::vector<int> m = subdivisions(mesh, areas, h, o);

    const TriangleMesh kept = solidSurface(solid);
    internal::EmbreeScene keptScene, meshScene;  // the solid's surface; the mesh itself
    if (!kept.triangles.empty()) internal::addTriangles(keptScene, kept);
    rtcCommitScene(keptScene.scene);
    internal::addTriangles(meshScene, mesh);
    rtcCommitScene(meshScene.scene);

    std::vector<TriangleSums> sums(mesh.triangles.size());
    const Vec3 diagonal = solid.lattice.bounds().size();
    const float far = float(glm::length(diagonal) / h);  // no surface kept at all: farther than the lattice
    const float lost = float(o.lostDistanceVoxels), thinT = float(o.thinVoxels * h), tnear = float(1e-3 * h);
    const SampleContext context{solid, kept, keptScene.scene, meshScene.scene, normals, diag.closed, h, far, lost, thinT, tnear};
    tbb::parallel_for(tbb::blocked_range<size_t>(0, mesh.triangles.size()), [&](const tbb::blocked_range<size_t>& range) {
        for (size_t t = range.begin(); t != range.end(); ++t) sums[t] = sampleTriangle(context, mesh, t, m[t], areas[t]);
    });
    combineSums(sums, areas, m, r);
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return r;
}

}  // namespace transformable
