// Cross-examination against OpenVDB's own level set route: meshToLevelSet, then the
// interior mask of sdfInteriorMask, whose active tiles must be counted with its voxels.
#include "Shapes.h"
#include "transformable/ExtractParts.h"
#include "transformable/Voxelize.h"

#include <gtest/gtest.h>
#include <openvdb/openvdb.h>
#include <openvdb/tools/LevelSetUtil.h>
#include <openvdb/tools/MeshToVolume.h>

using namespace transformable;

TEST(OpenVdb, InteriorMaskWithTilesAgreesWithOurInsideTest) {
    openvdb::initialize();
    const TriangleMesh m = shapes::sphere(Vec3(0.0), 1.0);
    const Solid s = voxelize(m).solid;
    std::vector<openvdb::Vec3s> points;
    for (const auto& p : m.vertices) points.emplace_back(float(p.x), float(p.y), float(p.z));
    std::vector<openvdb::Vec3I> tris;
    for (const auto& t : m.triangles) tris.emplace_back(t[0], t[1], t[2]);
    auto xform = openvdb::math::Transform::createLinearTransform(s.lattice.h);
    xform->postTranslate(openvdb::Vec3d(s.lattice.origin.x, s.lattice.origin.y, s.lattice.origin.z));
    const auto ls = openvdb::tools::meshToLevelSet<openvdb::FloatGrid>(*xform, points, tris, 3.0f);
    const auto mask = openvdb::tools::sdfInteriorMask(*ls);
    const double withTiles = double(mask->activeVoxelCount());
    const double leavesOnly = double(mask->tree().activeLeafVoxelCount());
    EXPECT_NEAR(withTiles, double(s.interiorVoxels), 0.005 * double(s.interiorVoxels));
    // The mask really holds tiles: counting leaf voxels alone misses part of the sphere.
    EXPECT_LT(leavesOnly, 0.9 * withTiles);
}

TEST(OpenVdb, SolidBecomesALevelSetAndAnInteriorMaskWithTiles) {
    const Solid s = voxelize(shapes::sphere(Vec3(0.0), 1.0)).solid;
    const SolidGridStats g = solidGridStats(s);
    // The mask holds the voxels at least half inside, a count that matches the inside test.
    EXPECT_NEAR(double(g.interiorActiveVoxels), double(s.interiorVoxels), 0.002 * double(s.interiorVoxels));
    // Pruned: the deep interior is tiles, which a leaf-only count would miss.
    EXPECT_GT(g.interiorTiles, 0u);
    EXPECT_LT(g.interiorLeafVoxels, g.interiorActiveVoxels);
    EXPECT_GT(g.levelSetActiveVoxels, 0u);
}
