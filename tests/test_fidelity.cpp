// Fidelity.h: distances from the mesh to the voxel solid, against analytic cases.
#include "Shapes.h"
#include "transformable/Fidelity.h"
#include "transformable/Pipeline.h"
#include "transformable/Voxelize.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <vector>

using namespace transformable;

namespace {

VoxelizeResult voxelizeAt(const TriangleMesh& m, double h) {
    VoxelizeOptions o;
    o.voxelSize = h;
    return voxelize(m, o);
}

TriangleMesh twoShells(const TriangleMesh& a, const TriangleMesh& b) {
    TriangleMesh m = a;
    m.append(b);
    return m;
}

}  // namespace

// A box whose faces lie on voxel faces: the solid's surface (the zero level of the
// occupancies) lies on the faces and rounds the 12 edges by under a voxel, whatever the
// resolution. So every sample is within a voxel (nothing lost), the largest distance is the
// same at every resolution, and the mean, the edges' share of the area, halves each time the
// box doubles in voxels (perimeter over area). Nothing is thin (4 voxels at the thinnest).
TEST(Fidelity, BoxOnTheLatticeIsKeptUpToItsRoundedEdges) {
    const TriangleMesh m = shapes::box(Vec3(0.0), Vec3(0.8, 0.6, 0.4));
    std::vector<FidelityResult> f;
    for (double h : {0.1, 0.05, 0.025}) {
        f.push_back(measureFidelity(m, voxelizeAt(m, h).solid));
        EXPECT_LT(f.back().maxDistanceVoxels, 1.0) << h;
        EXPECT_EQ(f.back().areaLostFraction, 0.0) << h;
        EXPECT_EQ(f.back().thinFeatureFraction, 0.0) << h;
        EXPECT_NEAR(f.back().area, 2.0 * (0.48 + 0.32 + 0.24), 1e-9);
        EXPECT_GE(f.back().samples, size_t(2.0 * f.back().area / (h * h)));
    }
    for (size_t k = 1; k < f.size(); ++k) {
        EXPECT_NEAR(f[k].meanDistanceVoxels / f[k - 1].meanDistanceVoxels, 0.5, 0.1) << k;
        EXPECT_NEAR(f[k].maxDistanceVoxels, f[0].maxDistanceVoxels, 0.05) << k;
    }
    // A face off the lattice (0.3 voxels past the last inside voxel) is found within a few
    // tenths of a voxel, by the occupancy's linear interpolation: inside the [0, 0.3] bound.
    const double h = 0.025;
    const TriangleMesh off = shapes::box(Vec3(0.0), Vec3(32.3, 24.0, 16.0) * h);
    const FidelityResult g = measureFidelity(off, voxelizeAt(off, h).solid);
    EXPECT_GT(g.meanDistanceVoxels, f.back().meanDistanceVoxels);
    EXPECT_LT(g.meanDistanceVoxels, f.back().meanDistanceVoxels + 0.3 * (24.0 * 16.0) / (2.0 * (32.3 * 24 + 32.3 * 16 + 24 * 16)));
    EXPECT_EQ(g.areaLostFraction, 0.0);
}

// A box 1.4 voxels thick is all thin; three voxels thick, none of it is.
TEST(Fidelity, ThicknessAgainstTwoVoxels) {
    const double h = 0.1;
    const TriangleMesh thin = shapes::box(Vec3(0.0), Vec3(20.0, 20.0, 1.4) * h);
    const FidelityResult a = measureFidelity(thin, voxelizeAt(thin, h).solid);
    // The four rims (1.4 voxels high) are 20 voxels across: not thin.
    const double rims = 4.0 * 20.0 * 1.4, faces = 2.0 * 20.0 * 20.0;
    EXPECT_NEAR(a.thinFeatureFraction, faces / (faces + rims), 1e-3);
    const TriangleMesh thick = shapes::box(Vec3(0.0), Vec3(20.0, 20.0, 3.0) * h);
    EXPECT_EQ(measureFidelity(thick, voxelizeAt(thick, h).solid).thinFeatureFraction, 0.0);
}

// A sphere, at several resolutions: every sample within a voxel (nothing lost, nothing
// thin), and the surface second-order accurate: the mean distance in voxels halves each time
// the resolution doubles (in the sphere's units it falls fourfold).
TEST(Fidelity, SphereIsKeptAtEveryResolution) {
    const TriangleMesh s = shapes::sphere(Vec3(0.1, -0.2, 0.3), 1.0, 128, 64);
    std::vector<double> mean;
    for (long long res : {16, 32, 64, 128}) {
        VoxelizeOptions o;
        o.resolution = res;
        const VoxelizeResult v = voxelize(s, o);
        const FidelityResult f = measureFidelity(s, v.solid);
        EXPECT_LT(f.maxDistanceVoxels, 1.0) << res;
        EXPECT_EQ(f.areaLostFraction, 0.0) << res;
        EXPECT_EQ(f.thinFeatureFraction, 0.0) << res;
        EXPECT_EQ(f.hiddenFraction, 0.0) << res;
        mean.push_back(f.meanDistanceVoxels);
    }
    for (size_t k = 1; k < mean.size(); ++k) EXPECT_NEAR(mean[k] / mean[k - 1], 0.5, 0.15) << k;
}

// A slab 0.3 voxels thick, between two layers of voxel centres and 5 voxels from a box:
// no voxel of it is inside, so its whole area is lost, and its two faces are thin.
TEST(Fidelity, SlabThinnerThanAVoxelIsLost) {
    const double h = 0.1;
    const TriangleMesh box = shapes::box(Vec3(0.0), Vec3(10.0, 10.0, 10.0) * h);
    const TriangleMesh slab = shapes::box(Vec3(15.0, 0.0, 4.1) * h, Vec3(25.0, 10.0, 4.4) * h);
    const TriangleMesh m = twoShells(box, slab);
    const VoxelizeResult v = voxelizeAt(m, h);
    const FidelityResult f = measureFidelity(m, v.solid);
    const double boxArea = 600.0, slabFaces = 200.0, slabRims = 2.0 * (10.0 + 10.0) * 0.3;
    const double total = boxArea + slabFaces + slabRims;
    EXPECT_NEAR(f.areaLostFraction, (slabFaces + slabRims) / total, 1e-3);
    EXPECT_NEAR(f.thinFeatureFraction, slabFaces / total, 1e-3);
    EXPECT_GT(f.maxDistanceVoxels, 5.0);
    // At a voxel size under the slab's thickness it is kept.
    const FidelityResult fine = measureFidelity(m, voxelizeAt(m, 0.01).solid);
    EXPECT_EQ(fine.areaLostFraction, 0.0);
    EXPECT_LT(fine.maxDistanceVoxels, 1.0);
}

// An open mesh (the box without its top) is measured too; its thickness is taken both ways.
TEST(Fidelity, OpenMeshIsMeasured) {
    const double h = 0.05;
    TriangleMesh m = shapes::sphere(Vec3(0.0), 1.0, 64, 32);
    m.triangles.resize(m.triangles.size() - 10);  // a hole near one pole
    ASSERT_FALSE(diagnose(m).closed);
    const VoxelizeResult v = voxelizeAt(m, h);
    const FidelityResult f = measureFidelity(m, v.solid);
    EXPECT_LT(f.maxDistanceVoxels, 1.0);
    EXPECT_EQ(f.areaLostFraction, 0.0);
    EXPECT_EQ(f.thinFeatureFraction, 0.0);
}

// The sample budget: a cap gives fewer samples and about the same figures.
TEST(Fidelity, SampleCapKeepsTheFigures) {
    const TriangleMesh s = shapes::sphere(Vec3(0.0), 1.0, 64, 32);
    VoxelizeOptions o;
    o.resolution = 64;
    const VoxelizeResult v = voxelize(s, o);
    const FidelityResult full = measureFidelity(s, v.solid);
    FidelityOptions capped;
    capped.maxSamples = 20000;
    const FidelityResult few = measureFidelity(s, v.solid, capped);
    EXPECT_LE(few.samples, 20000u);
    EXPECT_LT(few.samples, full.samples);
    EXPECT_NEAR(few.meanDistanceVoxels, full.meanDistanceVoxels, 0.02);
}

// The resolution search on a box and a slab 0.06 thick: at resolution 32 (voxel 0.078) the
// slab lies between two layers of voxel centres and is lost (its two faces are thin); the search returns the smallest probed resolution that keeps it, every
// probe below it loses it, and at that resolution the slab's area is no longer lost.
TEST(Fidelity, KeepingResolutionFindsWhereTheSlabIsKept) {
    const TriangleMesh m = twoShells(shapes::box(Vec3(0.0), Vec3(1.0)),
                                     shapes::box(Vec3(1.5, 0.0, 0.44), Vec3(2.5, 1.0, 0.50)));
    ResolutionSearchOptions o;
    o.from = 32;
    o.upTo = 256;
    const ResolutionSearch s = keepingResolution(m, nullptr, o);
    ASSERT_TRUE(s.ran());
    EXPECT_FALSE(s.probes.front().keeps);
    EXPECT_NEAR(s.probes.front().sourceThinLost, 2.0 / (6.0 + 2.0 + 4 * 0.06), 0.01);
    ASSERT_GT(s.resolution, 32);
    for (const auto& p : s.probes) EXPECT_EQ(p.keeps, p.resolution >= s.resolution) << p.resolution;
    EXPECT_EQ(s.resolution % 8, 0);
    VoxelizeOptions vo;
    vo.resolution = s.resolution;
    EXPECT_LE(measureFidelity(m, voxelize(m, vo).solid).thinLostFraction, kThinLostThreshold);
    bool probedBelow = false;
    for (const auto& p : s.probes) probedBelow |= p.resolution == s.resolution - 8;
    EXPECT_TRUE(probedBelow);  // the bisection stops within 8
}

// No seed and per-triangle sums added in order: the same figures on 1 and 2 threads.
TEST(Fidelity, SameOnOneAndTwoThreads) {
    const TriangleMesh m = twoShells(shapes::sphere(Vec3(0.0), 1.0, 64, 32),
                                     shapes::box(Vec3(1.2, -0.5, 0.0), Vec3(2.0, 0.5, 0.005)));
    VoxelizeOptions o;
    o.resolution = 64;
    const Solid s = voxelize(m, o).solid;
    FidelityResult one, two;
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
        one = measureFidelity(m, s);
    }
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
        two = measureFidelity(m, s);
    }
    EXPECT_GT(one.areaLostFraction, 0.0);
    EXPECT_EQ(one.maxDistanceVoxels, two.maxDistanceVoxels);
    EXPECT_EQ(one.meanDistanceVoxels, two.meanDistanceVoxels);
    EXPECT_EQ(one.areaLostFraction, two.areaLostFraction);
    EXPECT_EQ(one.thinFeatureFraction, two.thinFeatureFraction);
    EXPECT_EQ(one.thinLostFraction, two.thinLostFraction);
    EXPECT_EQ(one.samples, two.samples);
}
