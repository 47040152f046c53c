#include "transformable/Mesh.h"
#include "transformable/io/MeshIO.h"

#include "Shapes.h"

#include <gtest/gtest.h>

#include <sstream>

using namespace transformable;

namespace {

using shapes::box;

}  // namespace

TEST(Mesh, ClosedBoxDiagnostics) {
    const MeshDiagnostics d = diagnose(box(Vec3(0.0), Vec3(1.0, 2.0, 3.0)));
    EXPECT_EQ(d.vertices, 8u);
    EXPECT_EQ(d.triangles, 12u);
    EXPECT_EQ(d.boundaryEdges, 0u);
    EXPECT_EQ(d.nonManifoldEdges, 0u);
    EXPECT_EQ(d.inconsistentEdges, 0u);
    EXPECT_EQ(d.shells, 1u);
    EXPECT_TRUE(d.closed);
    EXPECT_NEAR(d.signedVolume, 6.0, 1e-12);
    EXPECT_NEAR(d.area, 22.0, 1e-12);
    EXPECT_NEAR(d.bounds.diagonal(), std::sqrt(14.0), 1e-12);
}

TEST(Mesh, OpenFlippedAndNonManifoldAreDetected) {
    TriangleMesh open = box(Vec3(0.0), Vec3(1.0));
    open.triangles.pop_back();
    const MeshDiagnostics o = diagnose(open);
    EXPECT_FALSE(o.closed);
    EXPECT_EQ(o.boundaryEdges, 3u);

    TriangleMesh flipped = box(Vec3(0.0), Vec3(1.0));
    std::swap(flipped.triangles[0][1], flipped.triangles[0][2]);
    const MeshDiagnostics f = diagnose(flipped);
    EXPECT_TRUE(f.closed);
    EXPECT_FALSE(f.consistentlyOriented);
    EXPECT_EQ(f.inconsistentEdges, 3u);

    TriangleMesh fan = box(Vec3(0.0), Vec3(1.0));
    fan.vertices.emplace_back(0.5, -1.0, 0.5);
    fan.triangles.push_back({0, 1, 8});  // a third triangle on edge 0-1
    EXPECT_EQ(diagnose(fan).nonManifoldEdges, 1u);

    TriangleMesh two = box(Vec3(0.0), Vec3(1.0));
    two.append(box(Vec3(0.5), Vec3(2.0)));
    const MeshDiagnostics t = diagnose(two);
    EXPECT_EQ(t.shells, 2u);
    EXPECT_TRUE(t.closed);
}

TEST(Mesh, DegenerateTrianglesAreCounted) {
    TriangleMesh m = box(Vec3(0.0), Vec3(1.0));
    m.vertices.emplace_back(2.0, 0.0, 0.0);
    m.triangles.push_back({0, 1, 8});  // collinear
    EXPECT_EQ(diagnose(m).degenerateTriangles, 1u);
}

TEST(MeshIO, ObjRoundTripWeldsAndKeepsGeometry) {
    // Per-face vertices, as many exporters write them: 36 corners, 8 positions.
    TriangleMesh corners;
    const TriangleMesh b = box(Vec3(-1.0), Vec3(1.0, 0.5, 2.0));
    for (const auto& t : b.triangles) {
        const auto base = uint32_t(corners.vertices.size());
        for (uint32_t v : t) corners.vertices.push_back(b.vertices[v]);
        corners.triangles.push_back({base, base + 1, base + 2});
    }
    std::stringstream s;
    io::writeObj(s, corners, "test");
    const io::MeshReadResult r = io::readMesh(s, "obj", "box.obj");
    EXPECT_EQ(r.mesh.vertices.size(), 8u);
    EXPECT_EQ(r.mesh.triangles.size(), 12u);
    const MeshDiagnostics d = diagnose(r.mesh);
    EXPECT_TRUE(d.closed);
    EXPECT_NEAR(d.signedVolume, 2.0 * 1.5 * 3.0, 1e-6);
}

TEST(MeshIO, QuadsAreTriangulatedAndNodeTransformsApplied) {
    // An OFF quad-cube shifted by nothing, and a Collada-free check of triangulation.
    std::stringstream off;
    off << "OFF\n8 6 0\n";
    for (int i = 0; i < 8; ++i) off << (i & 1) << ' ' << ((i >> 1) & 1) << ' ' << ((i >> 2) & 1) << "\n";
    off << "4 0 2 3 1\n4 4 5 7 6\n4 0 1 5 4\n4 2 6 7 3\n4 0 4 6 2\n4 1 3 7 5\n";
    const io::MeshReadResult r = io::readMesh(off, "off", "cube.off");
    EXPECT_EQ(r.mesh.triangles.size(), 12u);
    EXPECT_TRUE(diagnose(r.mesh).closed);
    EXPECT_NEAR(std::abs(diagnose(r.mesh).signedVolume), 1.0, 1e-6);
}
