#include "LatticeSampling.h"
#include "Shapes.h"
#include "transformable/Error.h"
#include "transformable/Voxelize.h"

#include <gtest/gtest.h>

#include <random>

using namespace transformable;
using shapes::kPi;

namespace {

double relErr(double got, double want) { return std::abs(got - want) / want; }

}  // namespace

TEST(Voxelize, BoxVolumeWithinHalfPercent) {
    const TriangleMesh m = shapes::box(Vec3(-0.3, 0.1, -0.71), Vec3(0.9, 0.55, 0.2));
    const VoxelizeResult r = voxelize(m);
    EXPECT_EQ(r.solid.insideTest, InsideTest::Winding);
    EXPECT_LT(relErr(r.solid.volume(), 1.2 * 0.45 * 0.91), 0.005) << r.solid.volume();
    EXPECT_NEAR(r.solid.lattice.h, 1.2 / 128, 1e-12);
}

TEST(Voxelize, SphereTorusCylinderWithinHalfPercent) {
    const TriangleMesh s = shapes::sphere(Vec3(0.1, -0.2, 0.3), 1.0);
    const TriangleMesh t = shapes::torus(1.0, 0.35);
    const TriangleMesh c = shapes::cylinder(0.5, -1.0, 1.5);
    for (const TriangleMesh* m : {&s, &t, &c}) {
        const double truth = diagnose(*m).signedVolume;  // the polyhedron's own volume
        const VoxelizeResult r = voxelize(*m);
        EXPECT_LT(relErr(r.solid.volume(), truth), 0.005) << r.solid.volume() << " vs " << truth;
    }
    // The tessellations are fine enough to stand for the analytic solids too.
    EXPECT_LT(relErr(voxelize(s).solid.volume(), 4.0 / 3.0 * kPi), 0.005);
    EXPECT_LT(relErr(voxelize(t).solid.volume(), 2 * kPi * kPi * 1.0 * 0.35 * 0.35), 0.005);
    EXPECT_LT(relErr(voxelize(c).solid.volume(), kPi * 0.25 * 2.5), 0.005);
}

TEST(Voxelize, SphereWithScatteredHolesUsesParityVote) {
    TriangleMesh m = shapes::sphere(Vec3(0.0), 1.0, 128, 64);
    std::mt19937 rng(7);
    std::uniform_int_distribution<size_t> pick(0, m.triangles.size() - 1);
    for (int k = 0; k < 40; ++k) m.triangles.erase(m.triangles.begin() + long(pick(rng)));
    const MeshDiagnostics d = diagnose(m);
    ASSERT_FALSE(d.closed);
    const VoxelizeResult r = voxelize(m);
    EXPECT_EQ(r.solid.insideTest, InsideTest::ParityVote);
    EXPECT_LT(relErr(r.solid.volume(), 4.0 / 3.0 * kPi), 0.02) << r.solid.volume();
}

TEST(Voxelize, SphereWithAThirdOfTrianglesFlipped) {
    TriangleMesh m = shapes::sphere(Vec3(0.0), 1.0, 128, 64);
    const double clean = voxelize(m).solid.volume();
    std::mt19937 rng(3);
    std::uniform_int_distribution<int> third(0, 2);
    for (auto& t : m.triangles)
        if (third(rng) == 0) std::swap(t[1], t[2]);
    ASSERT_FALSE(diagnose(m).consistentlyOriented);
    const VoxelizeResult r = voxelize(m);
    EXPECT_GT(r.reorientedTriangles, m.triangles.size() / 4);
    EXPECT_LT(relErr(r.solid.volume(), clean), 0.02);
    // Entirely inside out: still the same solid.
    for (auto& t : m.triangles) std::swap(t[1], t[2]);
    EXPECT_LT(relErr(voxelize(m).solid.volume(), clean), 0.02);
}

TEST(Voxelize, OverlappingSpheresCountTheirUnionOnce) {
    const double r = 1.0, d = 1.0;
    TriangleMesh m = shapes::sphere(Vec3(0.0), r);
    m.append(shapes::sphere(Vec3(d, 0, 0), r));
    const double lens = kPi * (4 * r + d) * (2 * r - d) * (2 * r - d) / 12.0;
    const double unionVolume = 2 * 4.0 / 3.0 * kPi * r * r * r - lens;
    const VoxelizeResult v = voxelize(m);
    EXPECT_EQ(v.solid.insideTest, InsideTest::Winding);
    EXPECT_LT(relErr(v.solid.volume(), unionVolume), 0.02) << v.solid.volume() << " vs " << unionVolume;
}

TEST(Voxelize, NoVolumeIsAnErrorNotAnEmptySolid) {
    TriangleMesh plane;
    plane.vertices = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 1, 0), Vec3(0, 1, 0)};
    plane.triangles = {{0, 1, 2}, {0, 2, 3}};
    try {
        voxelize(plane, {}, "plane.obj");
        ADD_FAILURE() << "a plane was voxelized";
    } catch (const InputError& e) {
        EXPECT_EQ(e.file(), "plane.obj");
        EXPECT_NE(std::string(e.what()).find("no volume"), std::string::npos);
    }
    VoxelizeOptions o;
    o.resolution = 100000;
    o.maxVoxels = 1000000;
    EXPECT_THROW(voxelize(shapes::box(Vec3(0.0), Vec3(1.0)), o), InputError);
}

TEST(Voxelize, ExplicitVoxelSizeAndAlignment) {
    const TriangleMesh m = shapes::box(Vec3(0.0), Vec3(1.0));
    VoxelizeOptions o;
    o.voxelSize = 0.01;
    o.alignToGiven = true;
    o.alignTo = Vec3(0.123, 0.456, 0.789);
    const Solid s = voxelize(m, o).solid;
    EXPECT_DOUBLE_EQ(s.lattice.h, 0.01);
    const Vec3 phase = (s.lattice.origin - o.alignTo) / 0.01;
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(phase[k], std::round(phase[k]), 1e-6);
    EXPECT_LT(relErr(s.volume(), 1.0), 0.005);
}

TEST(Voxelize, OverlappingShellsAreDetected) {
    TriangleMesh two = shapes::sphere(Vec3(0.0), 1.0, 64, 32);
    two.append(shapes::sphere(Vec3(1.0, 0, 0), 1.0, 64, 32));
    EXPECT_TRUE(voxelize(two).overlappingShells);
    TriangleMesh apart = shapes::sphere(Vec3(0.0), 1.0, 64, 32);
    apart.append(shapes::sphere(Vec3(2.5, 0, 0), 1.0, 64, 32));
    EXPECT_FALSE(voxelize(apart).overlappingShells);
}

// The row walk that the incremental objective and the border test use gives each voxel's
// lattice coordinates, whatever voxel a walk starts from; the border test finds a solid that
// reaches its lattice's outer layer and no other.
TEST(Voxelize, LatticeWalkGivesEachVoxelsCoordinatesAndFindsTheBorder) {
    const TriangleMesh m = shapes::torus(1.0, 0.35, 64, 32);
    VoxelizeOptions o;
    o.resolution = 40;
    const Solid padded = voxelize(m, o).solid;
    ASSERT_GT(padded.size(), 1000u);
    std::mt19937 rng(3);
    for (int trial = 0; trial < 20; ++trial) {
        size_t a = rng() % padded.size(), b = rng() % padded.size();
        if (a > b) std::swap(a, b);
        size_t visited = 0;
        internal::forEachVoxelIjk(padded, a, b + 1, [&](size_t v, int i, int j, int k) {
            const auto c = padded.lattice.ijk(padded.voxel[v]);
            ASSERT_EQ(c[0], i);
            ASSERT_EQ(c[1], j);
            ASSERT_EQ(c[2], k);
            ASSERT_EQ(v, a + visited);
            ++visited;
        });
        EXPECT_EQ(visited, b + 1 - a);
    }
    EXPECT_FALSE(internal::touchesBorder(padded));
    o.padding = 0;
    EXPECT_TRUE(internal::touchesBorder(voxelize(m, o).solid));
    // One voxel moved onto the outer layer (the last lattice voxel) is found.
    Solid moved = padded;
    moved.voxel.back() = uint32_t(moved.lattice.count() - 1);
    EXPECT_TRUE(internal::touchesBorder(moved));
}
