// The second level (Refine.h), the distance transform under it and the design metrics
// (Quality.h).
#include "DistanceTransform.h"
#include "LatticeSampling.h"
#include "Shapes.h"
#include "TargetField.h"
#include "TestUtil.h"
#include "transformable/BoneTransform.h"
#include "transformable/Pictures.h"
#include "transformable/Pipeline.h"
#include "transformable/Quality.h"
#include "transformable/Refine.h"
#include "transformable/io/ImageIO.h"
#include "transformable/io/SceneIO.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <random>

using namespace transformable;

TEST(DistanceTransform, MatchesBruteForce) {
    const int nx = 13, ny = 9, nz = 7;
    std::mt19937 rng(7);
    std::vector<float> f(size_t(nx) * ny * nz, internal::kFarSquared);
    std::vector<std::array<int, 3>> features;
    for (int n = 0; n < 6; ++n) {
        const std::array<int, 3> c = {int(rng() % nx), int(rng() % ny), int(rng() % nz)};
        features.push_back(c);
        f[(size_t(c[2]) * ny + size_t(c[1])) * nx + size_t(c[0])] = 0.0f;
    }
    internal::squaredDistanceTransform(f, nx, ny, nz);
    for (int k = 0; k < nz; ++k)
        for (int j = 0; j < ny; ++j)
            for (int i = 0; i < nx; ++i) {
                int best = 1 << 30;
                for (const auto& c : features)
                    best = std::min(best, (i - c[0]) * (i - c[0]) + (j - c[1]) * (j - c[1]) + (k - c[2]) * (k - c[2]));
                EXPECT_EQ(f[(size_t(k) * ny + size_t(j)) * nx + size_t(i)], float(best)) << i << " " << j << " " << k;
            }
}

namespace {

// A unit cube cut in two halves at x = 0.5, on its own lattice, and the cube as the target.
struct Halves {
    Solid cube, target;
    Labeling labeling;
};

Halves halves() {
    Halves h;
    VoxelizeOptions o;
    o.resolution = 40;
    h.cube = voxelize(shapes::box(Vec3(0.0), Vec3(1.0)), o).solid;
    h.target = voxelizeLike(shapes::box(Vec3(0.0), Vec3(1.0)), h.cube).solid;
    labelVoronoi(h.cube, {Site{Vec3(0.25, 0.5, 0.5), Vec3(0.25, 0.5, 0.5)}, Site{Vec3(0.75, 0.5, 0.5), Vec3(0.75, 0.5, 0.5)}},
                 h.labeling);
    return h;
}

QualityInput qualityOf(const Halves& h, const std::vector<RigidTransform>& t) {
    QualityInput q;
    q.source = &h.cube;
    q.kept = &h.cube;
    q.labeling = &h.labeling;
    q.transforms = t;
    q.target = &h.target;
    return q;
}

}  // namespace

TEST(Quality, HandComputedCases) {
    const Halves h = halves();
    // In place: the model is the target.
    const DesignQuality a = measureDesign(qualityOf(h, {RigidTransform{}, RigidTransform{}}));
    EXPECT_EQ(a.endPoseOverlapFraction, 0.0);
    EXPECT_NEAR(a.targetPrecision, 1.0, 1e-9);
    EXPECT_NEAR(a.targetRecall, 1.0, 1e-9);
    EXPECT_NEAR(a.targetIou, 1.0, 1e-9);
    EXPECT_NEAR(a.silhouette.front, 1.0, 1e-9);
    EXPECT_NEAR(a.partsVolumeFraction, 1.0, 1e-12);
    EXPECT_NEAR(a.largestPartFraction, 0.5, 0.01);
    EXPECT_EQ(a.sourceSurfaceKept, 1.0);
    EXPECT_EQ(a.maxComponents, 1);
    // The right half slid left by a quarter: a quarter of the part volume lies in both
    // halves; the model is x in [0, 0.75].
    RigidTransform slide;
    slide.translation = Vec3(-0.25, 0.0, 0.0);
    const DesignQuality b = measureDesign(qualityOf(h, {RigidTransform{}, slide}));
    EXPECT_NEAR(b.endPoseOverlapFraction, 0.25, 0.02);
    EXPECT_NEAR(b.targetPrecision, 1.0, 0.01);
    EXPECT_NEAR(b.targetRecall, 0.75, 0.02);
    EXPECT_NEAR(b.targetIou, 0.75, 0.02);
    EXPECT_NEAR(b.silhouette.front, 0.75, 0.03);  // along z: x in [0, 0.75] of [0, 1]
    EXPECT_NEAR(b.silhouette.side, 1.0, 1e-9);    // along x: the whole square
    EXPECT_NEAR(b.silhouette.top, 0.75, 0.03);    // along y
    // Lifted clear of the target by two cube sizes: nothing inside.
    RigidTransform lift;
    lift.translation = Vec3(0.0, 2.0, 0.0);
    const DesignQuality c = measureDesign(qualityOf(h, {lift, lift}));
    EXPECT_EQ(c.targetPrecision, 0.0);
    EXPECT_EQ(c.targetIou, 0.0);
    EXPECT_EQ(c.silhouette.side, 0.0);
}

// The views behind the silhouette IoU (silhouetteViews) and their picture (silhouettes.png):
// each view's iou() is the figure measureDesign reports; the views are oriented as stated
// (left-right across the front view, rows from the top); and the picture, written as a PNG
// and read back, holds each class of pixel scale^2 times in its colour.
TEST(Quality, SilhouetteViewsAndTheirPicture) {
    const Halves h = halves();
    RigidTransform slide;
    slide.translation = Vec3(-0.25, 0.0, 0.0);
    const QualityInput in = qualityOf(h, {RigidTransform{}, slide});
    const DesignQuality q = measureDesign(in);
    const SilhouetteViews v = silhouetteViews(in);
    EXPECT_EQ(v.front.iou(), q.silhouette.front);
    EXPECT_EQ(v.side.iou(), q.silhouette.side);
    EXPECT_EQ(v.top.iou(), q.silhouette.top);
    ASSERT_EQ(v.front.pixel.size(), size_t(v.front.width) * size_t(v.front.height));
    // The model is x in [0, 0.75] of the target's [0, 1]: across the front view, model and
    // target show together on the left and the target alone on the right.
    int firstBoth = -1, lastTarget = -1;
    for (int x = 0; x < v.front.width; ++x)
        for (int y = 0; y < v.front.height; ++y) {
            const uint8_t p = v.front.pixel[size_t(y) * size_t(v.front.width) + size_t(x)];
            if (p == (SilhouetteView::kModel | SilhouetteView::kTarget) && firstBoth < 0) firstBoth = x;
            if (p == SilhouetteView::kTarget) lastTarget = x;
        }
    ASSERT_GE(firstBoth, 0);
    EXPECT_GT(lastTarget, firstBoth);
    // Lifted by two cube sizes: the model alone shows above the target alone.
    RigidTransform lift;
    lift.translation = Vec3(0.0, 2.0, 0.0);
    const SilhouetteViews up = silhouetteViews(qualityOf(h, {lift, lift}));
    int modelRow = -1, targetRow = -1;
    for (int y = 0; y < up.front.height; ++y)
        for (int x = 0; x < up.front.width; ++x) {
            const uint8_t p = up.front.pixel[size_t(y) * size_t(up.front.width) + size_t(x)];
            if (p == SilhouetteView::kModel && modelRow < 0) modelRow = y;
            if (p == SilhouetteView::kTarget && targetRow < 0) targetRow = y;
        }
    ASSERT_GE(modelRow, 0);
    EXPECT_LT(modelRow, targetRow);
    // The picture, one view at a time, through a PNG file.
    const std::filesystem::path dir = testutil::tempDir("silhouettes");
    const SilhouetteView* views[3] = {&v.front, &v.side, &v.top};
    for (int a = 0; a < 3; ++a) {
        SilhouetteViews one;
        (a == 0 ? one.front : a == 1 ? one.side : one.top) = *views[a];
        const int scale = 3;
        const std::string path = (dir / ("view" + std::to_string(a) + ".png")).string();
        io::writePng(path, silhouettePicture(one, scale));
        const Image im = io::readPng(path);
        size_t counted[4] = {0, 0, 0, 0}, expected[4] = {0, 0, 0, 0};
        for (uint8_t p : views[a]->pixel) expected[p & 3] += size_t(scale) * size_t(scale);
        for (int y = 0; y < im.height - kSilhouetteLegendHeight; ++y)
            for (int x = 0; x < im.width; ++x) {
                const uint8_t* c = &im.rgb[3 * (size_t(y) * size_t(im.width) + size_t(x))];
                auto is = [&](const std::array<uint8_t, 3>& k) { return c[0] == k[0] && c[1] == k[1] && c[2] == k[2]; };
                counted[3] += is(kSilhouetteBoth);
                counted[1] += is(kSilhouetteModel);
                counted[2] += is(kSilhouetteTarget);
            }
        EXPECT_EQ(counted[3], expected[3]) << "view " << a;
        EXPECT_EQ(counted[1], expected[1]) << "view " << a;
        EXPECT_EQ(counted[2], expected[2]) << "view " << a;
        EXPECT_GT(expected[3], 0u) << "view " << a;
    }
    std::filesystem::remove_all(dir);
}

TEST(Quality, ComponentsAndSurfaceKept) {
    Halves h = halves();
    // Two voxels of part 0 far inside part 1: part 0 now has three pieces.
    const VoxelLattice& l = h.cube.lattice;
    std::vector<size_t> moved;
    for (size_t v = 0; v < h.cube.size() && moved.size() < 2; ++v)
        if (h.labeling.label[v] == 1 && std::abs(h.cube.x[v] - 0.8f) < 0.02f && std::abs(h.cube.y[v] - (moved.empty() ? 0.3f : 0.7f)) < 0.02f &&
            std::abs(h.cube.z[v] - 0.5f) < 0.02f)
            moved.push_back(v);
    ASSERT_EQ(moved.size(), 2u);
    for (size_t v : moved) h.labeling.label[v] = 0;
    recountLabeling(h.cube, h.labeling, 2);
    EXPECT_EQ(componentsPerPart(h.cube, h.labeling), (std::vector<int>{3, 1}));
    // A kept solid without one surface voxel keeps all but that one.
    Solid kept = h.cube;
    size_t surface = 0;
    for (size_t v = 0; v < h.cube.size(); ++v)
        if (h.cube.weight[v] < kFullOccupancy / 2) ++surface;
    kept.occupancy[h.cube.voxel[0]] = 0;
    QualityInput q = qualityOf(h, {RigidTransform{}, RigidTransform{}});
    q.kept = &kept;
    EXPECT_LT(measureDesign(q).sourceSurfaceKept, 1.0);
    EXPECT_GT(measureDesign(q).sourceSurfaceKept, 1.0 - 2.0 / double(surface));
    (void)l;
}

namespace {

struct Refined {
    PreparedScene scene;
    SegmentResult segmentation;
};

Refined segmented(const std::string& name, long long resolution) {
    Scene s = io::readScene((std::filesystem::path(TRANSFORMABLE_SOURCE_DIR) / "scenes" / name / "scene.json").string());
    s.resolution = resolution;
    Refined r;
    r.scene = prepareScene(s);
    SegmentOptions so;
    so.maxIterations = 60;
    so.seed = 3;
    r.segmentation = segment(r.scene.segmentInput(), so);
    return r;
}

RefineResult refineOnThreads(const Refined& r, const RefineOptions& o, size_t threads) {
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, threads);
    return refineScene(r.scene, r.segmentation, o);
}

// The reflection about a plane, as a rigid map (computed here, independently of Refine.cpp).
RigidTransform reflectionAbout(const Plane& plane) {
    const Vec3 n = glm::normalize(plane.normal);
    RigidTransform m;
    m.rotation = glm::dmat3(1.0) - 2.0 * glm::outerProduct(n, n);
    m.translation = 2.0 * glm::dot(plane.point, n) * n;
    return m;
}

DesignQuality quality(const Refined& r, const Solid& kept, const Labeling& lab) {
    QualityInput q;
    q.source = &r.scene.source.solid;
    q.kept = &kept;
    q.labeling = &lab;
    q.transforms = r.segmentation.transforms;
    q.target = r.scene.hasTarget() ? &r.scene.target.solid : nullptr;
    q.leftRight = r.scene.prepared.plane.normal;
    return q.target ? measureDesign(q) : measureDesign(q);
}

// A refinement's design, measured with its own transforms.
DesignQuality quality(const Refined& r, const RefineResult& x) {
    QualityInput q;
    q.source = &r.scene.source.solid;
    q.kept = &x.kept;
    q.labeling = &x.labeling;
    q.transforms = x.transforms;
    q.target = r.scene.hasTarget() ? &r.scene.target.solid : nullptr;
    q.leftRight = r.scene.prepared.plane.normal;
    return measureDesign(q);
}

}  // namespace

// A scene name as a test name ("car-robot" -> "car_robot").
static std::string sceneParamName(const ::testing::TestParamInfo<const char*>& i) {
    std::string n = i.param;
    for (char& ch : n)
        if (ch == '-') ch = '_';
    return n;
}

class RefineScenes : public ::testing::TestWithParam<const char*> {};

// On each paper scene: the same labels on 1 and 2 threads; every part one piece holding
// its site; the whole outer surface kept; interior voxels left out only below the hollow
// depth; and the end-pose overlap no larger than the annealer's.
TEST_P(RefineScenes, DeterministicConnectedAndOverlapNoWorse) {
    const Refined r = segmented(GetParam(), 40);
    RefineOptions o;
    o.hollowVoxels = 2.0;
    const RefineResult one = refineOnThreads(r, o, 1), two = refineOnThreads(r, o, 2);
    EXPECT_EQ(one.labeling.label, two.labeling.label);
    EXPECT_EQ(one.kept.voxel, two.kept.voxel);
    for (size_t i = 0; i < one.labeling.labels(); ++i) {
        if (one.labeling.weight[i] == 0) continue;
        EXPECT_EQ(componentsPerPart(one.kept, one.labeling)[i], 1) << "part " << i;
        // The site voxel: at the bone centre of S, or its part's voxel nearest to it.
        ASSERT_GE(one.siteVoxels[i], 0);
        EXPECT_EQ(one.labeling.dense[size_t(one.siteVoxels[i])], i + 1) << "site of part " << i;
        const Bone& b = r.segmentation.skeleton.bones[size_t(r.segmentation.bones[i])];
        const Vec3 site = 0.5 * (r.segmentation.skeleton.joints[size_t(b.from)].position +
                                 r.segmentation.skeleton.joints[size_t(b.to)].position);
        const auto c = one.kept.lattice.ijk(size_t(one.siteVoxels[i]));
        EXPECT_LT(glm::length(one.kept.lattice.centre(c[0], c[1], c[2]) - site), 0.25 * r.scene.prepared.ds);
    }
    const DesignQuality before = quality(r, r.scene.source.solid, r.segmentation.labeling);
    const DesignQuality after = quality(r, one.kept, one.labeling);
    EXPECT_EQ(after.sourceSurfaceKept, 1.0);
    EXPECT_LE(after.endPoseOverlapFraction, before.endPoseOverlapFraction + 0.01);
    // The parts' volume is the kept solid's, counted here from its voxels: below the source's
    // wherever interior voxels were left out.
    uint64_t keptSum = 0;
    for (uint16_t w : one.kept.weight) keptSum += w;
    EXPECT_NEAR(after.partsVolumeFraction, double(keptSum) / double(r.scene.source.solid.weightSum), 1e-12);
    if (one.leftOut > 0) {
        EXPECT_LT(after.partsVolumeFraction, 1.0);
    }
    // Left-out voxels are all deeper than two voxels: none within two voxels of the outside.
    const Solid& s = r.scene.source.solid;
    const VoxelLattice& l = s.lattice;
    for (size_t v = 0; v < s.size(); ++v) {
        if (one.kept.occupancy[s.voxel[v]] > 0) continue;
        const auto c = l.ijk(s.voxel[v]);
        for (int dz = -2; dz <= 2; ++dz)
            for (int dy = -2; dy <= 2; ++dy)
                for (int dx = -2; dx <= 2; ++dx) {
                    if (dx * dx + dy * dy + dz * dz > 4) continue;
                    ASSERT_GE(s.occupancy[l.index(c[0] + dx, c[1] + dy, c[2] + dz)], (kFullOccupancy + 1) / 2)
                        << "a voxel within two voxels of the surface was left out";
                }
    }
}

INSTANTIATE_TEST_SUITE_P(Paper, RefineScenes, ::testing::Values("car-robot", "cylinder-toy", "board-chair"),
                         sceneParamName);

TEST(Refine, NoneKeepsTheLabels) {
    const Halves h = halves();
    const RefineResult r = keepLabels(h.cube, h.labeling);
    EXPECT_EQ(r.labeling.label, h.labeling.label);
    EXPECT_EQ(r.kept.weightSum, h.cube.weightSum);
}

// Fitting the transforms: the same result on 1 and 2 threads, mirrored parts stay mirrored
// about the sagittal plane, and the chair's transformed model fits its target better than
// with the annealer's transforms.
TEST(Refine, FittedTransformsStayMirroredAndFitBetter) {
    const Refined r = segmented("board-chair", 40);
    RefineOptions o;
    const RefineResult icm = refineScene(r.scene, r.segmentation, o);
    o.fitTransforms = true;
    const RefineResult one = refineOnThreads(r, o, 1), two = refineOnThreads(r, o, 2);
    EXPECT_EQ(one.labeling.label, two.labeling.label);
    ASSERT_EQ(one.transforms.size(), r.segmentation.transforms.size());
    const Vec3 n = glm::normalize(r.scene.prepared.plane.normal);
    const RigidTransform m = reflectionAbout(r.scene.prepared.plane);
    const Skeleton& S = r.segmentation.skeleton;
    size_t pairs = 0;
    for (size_t i = 0; i < one.transforms.size(); ++i)
        for (size_t k = 0; k < one.transforms.size(); ++k) {
            const Bone& a = S.bones[size_t(r.segmentation.bones[i])];
            const Bone& b = S.bones[size_t(r.segmentation.bones[k])];
            if (i == k || S.joints[size_t(a.to)].mirror != b.to) continue;
            // Mirrored at the start, so mirrored after: Tk = M Ti M on any point.
            const Vec3 p(0.3, 0.7, -0.2);
            const Vec3 mirrored = m.apply(one.transforms[i].apply(m.apply(p)));
            const Vec3 before = m.apply(r.segmentation.transforms[i].apply(m.apply(p)));
            if (glm::length(before - r.segmentation.transforms[k].apply(p)) > 1e-6) continue;
            EXPECT_LT(glm::length(mirrored - one.transforms[k].apply(p)), 1e-6) << "parts " << i << " and " << k;
            ++pairs;
        }
    EXPECT_GT(pairs, 0u);
    QualityInput qi;
    qi.source = &r.scene.source.solid;
    qi.target = &r.scene.target.solid;
    qi.leftRight = n;
    qi.kept = &icm.kept;
    qi.labeling = &icm.labeling;
    qi.transforms = icm.transforms;
    const DesignQuality before = measureDesign(qi);
    qi.kept = &one.kept;
    qi.labeling = &one.labeling;
    qi.transforms = one.transforms;
    const DesignQuality after = measureDesign(qi);
    EXPECT_GT(after.targetIou, before.targetIou);
    EXPECT_EQ(after.sourceSurfaceKept, 1.0);
    EXPECT_EQ(after.maxComponents, 1);
}

// The placed design (--refine place) on each paper scene: the same labels and transforms on
// 1 and 2 threads; every part one piece; the outer surface kept; every transform an
// axis-aligned turn that takes the source lattice onto one common lattice (so that two
// parts' images share whole voxels or none); mirrored parts mirrored to within half a voxel;
// where the lattice maps onto itself under the mirror (the cylinder's), mirror-symmetric
// labels; at most 1 % (2 % with symmetric labels) of the part volume inside another
// part at the end at resolution 64 (measured
// by Quality.h on its own lattice), and no more than the local fit leaves unless under
// 0.5 %; and the chair's silhouettes better than the fit's.
class PlaceScenes : public ::testing::TestWithParam<const char*> {};

TEST_P(PlaceScenes, AlignedConnectedAndNotInsideEachOther) {
    const Refined r = segmented(GetParam(), 64);
    const RefineOptions o = refineOptionsFor(RefinePreset::Place, 1.0);
    const RefineResult one = refineOnThreads(r, o, 1), two = refineOnThreads(r, o, 2);
    EXPECT_EQ(one.labeling.label, two.labeling.label);
    EXPECT_EQ(one.kept.voxel, two.kept.voxel);
    ASSERT_EQ(one.transforms.size(), two.transforms.size());
    for (size_t i = 0; i < one.transforms.size(); ++i)
        EXPECT_EQ(glm::length(one.transforms[i].translation - two.transforms[i].translation), 0.0) << "part " << i;
    const VoxelLattice& l = r.scene.source.solid.lattice;
    const Vec3 image0 = one.transforms[0].apply(l.origin);
    for (size_t i = 0; i < one.transforms.size(); ++i) {
        const glm::dmat3& R = one.transforms[i].rotation;
        for (int c = 0; c < 3; ++c)
            for (int k = 0; k < 3; ++k) EXPECT_TRUE(R[c][k] == 0.0 || std::abs(R[c][k]) == 1.0) << "part " << i;
        const Vec3 d = (one.transforms[i].apply(l.origin) - image0) / l.h;
        for (int a = 0; a < 3; ++a) EXPECT_NEAR(d[a], std::round(d[a]), 1e-6) << "part " << i << " axis " << a;
    }
    const Vec3 n = glm::normalize(r.scene.prepared.plane.normal);
    const RigidTransform m = reflectionAbout(r.scene.prepared.plane);
    const Skeleton& S = r.segmentation.skeleton;
    // Each part's mirror partner: the part whose bone joins the mirror joints of its bone's
    // (itself for a central part).
    std::vector<int> partner(one.transforms.size());
    for (size_t i = 0; i < partner.size(); ++i) {
        partner[i] = int(i);
        const Bone& a = S.bones[size_t(r.segmentation.bones[i])];
        auto mirrorOf = [&](int j) { return S.joints[size_t(j)].mirror >= 0 ? S.joints[size_t(j)].mirror : j; };
        for (size_t k = 0; k < partner.size(); ++k) {
            const Bone& b = S.bones[size_t(r.segmentation.bones[k])];
            if (k != i && mirrorOf(a.from) == b.from && mirrorOf(a.to) == b.to) partner[i] = int(k);
        }
    }
    for (size_t i = 0; i < one.transforms.size(); ++i) {
        const size_t k = size_t(partner[i]);
        if (k == i) continue;
        const Vec3 p = r.scene.prepared.sourceBounds.centre();
        const Vec3 mirrored = m.apply(one.transforms[i].apply(m.apply(p)));
        EXPECT_LT(glm::length(mirrored - one.transforms[k].apply(p)), 0.87 * l.h * 2.0) << "parts " << i << ", " << k;
    }
    bool symmetricLattice = false;
    // Mirror-symmetric labels: where a kept voxel's mirror image about the plane (the
    // reflection computed here) is a voxel centre of the lattice, that voxel is kept too and
    // belongs to the mirror partner of the voxel's part (itself for a central part). Checked
    // on the labels' dense grid.
    {
        size_t paired = 0, mirrored = 0;
        for (size_t v = 0; v < one.kept.size(); ++v) {
            const size_t c = one.kept.voxel[v];
            const auto ijk = l.ijk(c);
            const Vec3 ym = (m.apply(l.centre(ijk[0], ijk[1], ijk[2])) - l.origin) / l.h;
            const int mi = int(std::lround(ym.x)), mj = int(std::lround(ym.y)), mk = int(std::lround(ym.z));
            if (glm::length(ym - Vec3(mi, mj, mk)) > 0.25 || mi < 0 || mj < 0 || mk < 0 || mi >= l.nx || mj >= l.ny ||
                mk >= l.nz)
                continue;
            const size_t mc = l.index(mi, mj, mk);
            if (mc == c || r.scene.source.solid.occupancy[mc] == 0) continue;  // on the plane, or an asymmetric source voxel
            ++paired;
            mirrored += int(one.labeling.dense[mc]) - 1 == partner[size_t(one.labeling.dense[c]) - 1];
        }
        // The cylinder's lattice maps onto itself under the mirror at 64, the plane between
        // two rows of voxel centres (the car's and the chair's do not: their labels are free).
        if (std::string(GetParam()) == "cylinder-toy") {
            ASSERT_GT(paired, one.kept.size() / 2);
            // The last settling sweeps decide voxels alone (Refine.h), so a few percent may differ.
            EXPECT_GE(double(mirrored), 0.95 * double(paired)) << mirrored << " of " << paired << " voxels mirrored";
            symmetricLattice = true;
        }
    }
    QualityInput qi;
    qi.source = &r.scene.source.solid;
    qi.target = r.scene.hasTarget() ? &r.scene.target.solid : nullptr;
    qi.leftRight = n;
    qi.kept = &one.kept;
    qi.labeling = &one.labeling;
    qi.transforms = one.transforms;
    const DesignQuality q = measureDesign(qi);
    EXPECT_EQ(q.sourceSurfaceKept, 1.0);
    EXPECT_EQ(q.maxComponents, 1);
    // Symmetric labels leave more contact at 64: the toy's 1.8 % (docs/results.md: at most 0.5 % at 128).
    EXPECT_LE(q.endPoseOverlapFraction, symmetricLattice ? 0.02 : 0.01) << "at resolution 64";
    const RefineResult fit = refineScene(r.scene, r.segmentation, refineOptionsFor(RefinePreset::Fit, 1.0));
    qi.kept = &fit.kept;
    qi.labeling = &fit.labeling;
    qi.transforms = fit.transforms;
    const DesignQuality f = measureDesign(qi);
    EXPECT_LE(q.endPoseOverlapFraction, std::max(0.005, f.endPoseOverlapFraction));
    // The chair reads better placed; the car and the cylinder stay about where the fit is.
    if (std::string(GetParam()) == "board-chair") {
        EXPECT_GT(q.silhouette.front + q.silhouette.side, f.silhouette.front + f.silhouette.side);
    }
}

INSTANTIATE_TEST_SUITE_P(Paper, PlaceScenes, ::testing::Values("car-robot", "cylinder-toy", "board-chair"),
                         sceneParamName);

// Separation (RefineOptions::separateRounds): parts that the settling leaves inside each
// other (their voxels on the kept surface) are moved apart by their transforms, and each
// part stays one piece with the whole source surface kept. Measured at 128 on the
// truck (docs/results.md): 1.19 % of the part volume inside another part before, 0.49 % after.
TEST(Refine, SeparationMovesPartsOutOfEachOther) {
    for (const char* name : {"truck-humanoid", "car-robot"}) {
        SCOPED_TRACE(name);
        const Scene sc = io::readScene((std::filesystem::path(TRANSFORMABLE_SOURCE_DIR) / "scenes" / name / "scene.json").string());
        if (!std::filesystem::exists(sc.source)) GTEST_SKIP() << "assimp-testmodels not installed";
        const Refined r = segmented(name, 64);
        RefineOptions o = refineOptionsFor(RefinePreset::Place, 1.0);
        ASSERT_GE(o.separateRounds, 1);
        // Measured without confinement: with it, the car's parts at 64 end apart before the
        // separation (ConfinedPartsKeepToTheirBonesRegions).
        o.confineCost = -1.0;
        o.clearKept = false;  // the separation alone (ClearingLeavesNoPartInsideAnother has the clearing)
        const RefineResult with = refineScene(r.scene, r.segmentation, o);
        o.separateRounds = 0;
        const RefineResult without = refineScene(r.scene, r.segmentation, o);
        const DesignQuality a = quality(r, with), b = quality(r, without);
        // At 64 (measured): truck 0.89 % -> 0.46 %, car 0.74 % -> 0.31 %.
        EXPECT_LT(a.endPoseOverlapFraction, b.endPoseOverlapFraction) << "without separation " << b.endPoseOverlapFraction;
        EXPECT_EQ(a.sourceSurfaceKept, 1.0);
        EXPECT_EQ(a.maxComponents, 1);
    }
}

// Clearing (RefineOptions::clearKept, on with `place`): what the settling and the separation
// leave inside another part is the kept surface and the voxels that hold a part together;
// the kept-surface voxels among it are left out. Measured at 64 without confinement, where
// the separation leaves most (SeparationMovesPartsOutOfEachOther): the end-pose overlap,
// counted by Quality.h on its own lattice, falls at least tenfold, to at most 0.1 %, every
// part stays one piece, and at most 3 % of the outer surface is lost (measured: the car
// 0.53 % -> 0.02 % losing 1.2 % of its surface, the cylinder 0.55 % -> 0.01 % losing 2.5 %);
// the same labels on 1 and 2 threads. With confinement, the car and the cylinder lose nothing there (the paper
// scenes' placed designs at 64, AlignedConnectedAndNotInsideEachOther, keep the whole surface).
TEST(Refine, ClearingLeavesNoPartInsideAnother) {
    for (const char* name : {"car-robot", "cylinder-toy"}) {
        SCOPED_TRACE(name);
        const Refined r = segmented(name, 64);
        RefineOptions o = refineOptionsFor(RefinePreset::Place, 1.0);
        ASSERT_TRUE(o.clearKept);
        o.confineCost = -1.0;
        const RefineResult one = refineOnThreads(r, o, 1), two = refineOnThreads(r, o, 2);
        EXPECT_EQ(one.labeling.label, two.labeling.label);
        o.clearKept = false;
        const RefineResult without = refineScene(r.scene, r.segmentation, o);
        const DesignQuality a = quality(r, one), b = quality(r, without);
        std::printf("%s at 64, unconfined: end-pose overlap %.4f %% -> %.4f %%, %zu voxels cleared, surface kept %.4f\n", name,
                    100.0 * b.endPoseOverlapFraction, 100.0 * a.endPoseOverlapFraction, one.cleared, a.sourceSurfaceKept);
        ASSERT_GT(b.endPoseOverlapFraction, 0.0) << "nothing to clear";
        EXPECT_GT(one.cleared, 0u);
        EXPECT_EQ(without.cleared, 0u);
        EXPECT_LE(a.endPoseOverlapFraction, std::min(0.001, 0.1 * b.endPoseOverlapFraction));
        EXPECT_EQ(a.maxComponents, 1);
        EXPECT_LT(a.sourceSurfaceKept, 1.0);
        EXPECT_GE(a.sourceSurfaceKept, 0.97);
        EXPECT_EQ(one.leftOut, without.leftOut + one.cleared);
    }
}

// The pixel term (RefineOptions::pixelCost, on with `place` where a scene has a target
// model), on the chair at 128, where its weights were set (docs/results.md, "Pixels"): the
// front and side silhouettes, which count pixels, rise; and no part is lost to it, which
// `resite` ensures (without it the front right leg is cut off its site and kept as one
// voxel). The other scenes' labels under it are checked on 1 and 2 threads by
// AlignedConnectedAndNotInsideEachOther.
TEST(Refine, PixelTermRaisesTheSilhouettesAndLosesNoPart) {
    const Refined r = segmented("board-chair", 128);
    RefineOptions o = refineOptionsFor(RefinePreset::Place, 1.0);
    ASSERT_GE(o.pixelCost, 0.0);
    ASSERT_TRUE(o.resite);
    // Measured without confinement, which keeps the leg's voxels to the leg by itself, and
    // with the regions of the nearest bone (with the thickened ones the pixel term gains 0.029).
    o.confineCost = -1.0;
    o.regionThickness = 0.0;
    auto leastPart = [](const RefineResult& x) {
        double total = 0.0, least = std::numeric_limits<double>::infinity();
        for (size_t i = 0; i < x.labeling.labels(); ++i) total += double(x.labeling.weight[i]);
        for (size_t i = 0; i < x.labeling.labels(); ++i) least = std::min(least, double(x.labeling.weight[i]) / total);
        return least;
    };
    const RefineResult with = refineScene(r.scene, r.segmentation, o);
    const DesignQuality a = quality(r, with);
    EXPECT_GE(a.sourceSurfaceKept, 0.995);  // clearKept may leave out a few voxels of it
    EXPECT_EQ(a.maxComponents, 1);
    EXPECT_GT(leastPart(with), 0.02) << "the smallest part's share of the volume";
    o.resite = false;
    EXPECT_LT(leastPart(refineScene(r.scene, r.segmentation, o)), 0.001) << "without resite a leg is lost (measured)";
    o.resite = true;
    o.pixelCost = -1.0;
    const DesignQuality b = quality(r, refineScene(r.scene, r.segmentation, o));
    EXPECT_GT(a.silhouette.front + a.silhouette.side, b.silhouette.front + b.silhouette.side + 0.04)
        << "with " << a.silhouette.front << " / " << a.silhouette.side << ", without " << b.silhouette.front << " / "
        << b.silhouette.side;
}

// Placement variants (RefineOptions::placeVariant): each is deterministic on 1 and 2 threads,
// keeps the placement's guarantees (connected parts, the surface kept), and they differ from
// the best-scoring placement and from one another, so that --restarts and redesigns try
// different designs; with no slack every variant is the best-scoring placement.
TEST(Refine, PlacementVariantsDifferAndAreDeterministic) {
    const Refined r = segmented("car-robot", 64);
    RefineOptions o = refineOptionsFor(RefinePreset::Place, 1.0);
    ASSERT_EQ(o.placeVariant, 0u);
    const RefineResult best = refineScene(r.scene, r.segmentation, o);
    std::vector<RefineResult> variants;
    for (uint64_t k = 1; k <= 3; ++k) {
        o.placeVariant = k;
        const RefineResult one = refineOnThreads(r, o, 1), two = refineOnThreads(r, o, 2);
        EXPECT_EQ(one.labeling.label, two.labeling.label) << "variant " << k;
        const DesignQuality q = quality(r, one);
        EXPECT_EQ(q.maxComponents, 1) << "variant " << k;
        EXPECT_GE(q.sourceSurfaceKept, 0.995) << "variant " << k;  // clearKept may leave out a few voxels of it
        EXPECT_NE(one.labeling.label, best.labeling.label) << "variant " << k;
        for (const RefineResult& v : variants) EXPECT_NE(one.labeling.label, v.labeling.label) << "variant " << k;
        variants.push_back(one);
    }
    o.placeVariant = 2;
    o.placeSlack = 0.0;
    EXPECT_EQ(refineScene(r.scene, r.segmentation, o).labeling.label, best.labeling.label);
}

// Alpha-expansion in place of the ICM sweeps (RefineMethod::Expansion): each move is an exact
// minimum cut of the local energy with the other images frozen, so a refinement by it ends
// lower than it started; every part is one piece, the surface is kept, and the labels are
// the same on 1 and 2 threads. With the mirror symmetry on it is refused.
TEST(Refine, ExpansionStepsAreAnAlternative) {
    const Refined r = segmented("cylinder-toy", 48);
    RefineOptions o = refineOptionsFor(RefinePreset::Icm, 1.0);
    o.symmetric = false;
    o.method = RefineMethod::Expansion;
    const RefineResult one = refineOnThreads(r, o, 1), two = refineOnThreads(r, o, 2);
    EXPECT_EQ(one.labeling.label, two.labeling.label);
    EXPECT_LT(one.energyEnd, one.energyStart);
    EXPECT_GT(one.changed, 0u);
    const DesignQuality q = quality(r, one);
    EXPECT_EQ(q.maxComponents, 1);
    EXPECT_GE(q.sourceSurfaceKept, 0.995);
    o.method = RefineMethod::Icm;
    const RefineResult icm = refineScene(r.scene, r.segmentation, o);
    EXPECT_NE(icm.labeling.label, one.labeling.label);  // another minimizer
    o.method = RefineMethod::Expansion;
    o.symmetric = true;
    EXPECT_THROW(refineScene(r.scene, r.segmentation, o), std::invalid_argument);
}

// With confineCost (the place preset's), each part keeps to its target bone's region of space:
// the kept voxels whose image lies in another bone's region (off its border with the part's
// own) are fewer than a quarter of what the placed design without it leaves there, and at
// most 3 % of the kept voxels; the same labels on 1 and 2 threads, every part one piece, the
// outer surface kept, and no more of the part volume inside another part at the end.
TEST(Refine, ConfinedPartsKeepToTheirBonesRegions) {
    const Refined r = segmented("car-robot", 64);
    const RefineOptions confined = refineOptionsFor(RefinePreset::Place, 1.0);
    ASSERT_EQ(confined.confineCost, 20.0);  // the place preset confines
    RefineOptions placed = confined;
    placed.confineCost = -1.0;
    const RefineResult a = refineScene(r.scene, r.segmentation, placed);
    const RefineResult one = refineOnThreads(r, confined, 1), two = refineOnThreads(r, confined, 2);
    EXPECT_EQ(one.labeling.label, two.labeling.label);
    EXPECT_EQ(one.kept.voxel, two.kept.voxel);
    // The regions are the target field's (by thickness, Refine.ThickBonesKeepTheirFlesh): an
    // image is foreign when it lands in another part's region off the region's border.
    ASSERT_GT(confined.regionThickness, 0.0);
    const internal::TargetField field = internal::makeTargetField(r.scene.source.solid.lattice.h, &r.scene.target.solid,
                                                                  r.scene.prepared.target, r.segmentation.bones, 0.25, confined.regionThickness);
    auto foreign = [&](const RefineResult& x) {
        size_t n = 0;
        const VoxelLattice& G = field.grid;
        for (size_t v = 0; v < x.kept.size(); ++v) {
            const int part = int(x.labeling.label[v]);
            const Vec3 y = x.transforms[size_t(part)].apply(Vec3(x.kept.x[v], x.kept.y[v], x.kept.z[v]));
            const long long c = internal::voxelAt(G, y.x, y.y, y.z);
            if (c < 0 || field.region[size_t(c)] == part) continue;
            const auto ijk = G.ijk(size_t(c));
            bool border = false;  // a neighbour of the image's voxel is in the part's own region
            for (int a = 0; a < 3 && !border; ++a)
                for (int s = -1; s <= 1 && !border; s += 2) {
                    auto q = ijk;
                    q[a] += s;
                    if (q[0] < 0 || q[1] < 0 || q[2] < 0 || q[0] >= G.nx || q[1] >= G.ny || q[2] >= G.nz) continue;
                    border = field.region[G.index(q[0], q[1], q[2])] == part;
                }
            if (!border) ++n;
        }
        return n;
    };
    const size_t before = foreign(a), after = foreign(one);
    EXPECT_LT(4 * after, before) << after << " of " << one.kept.size() << " kept voxels in another bone's region, against " << before;
    EXPECT_LE(double(after), 0.03 * double(one.kept.size()));
    const DesignQuality qa = quality(r, a), qc = quality(r, one);
    EXPECT_EQ(qc.sourceSurfaceKept, 1.0);
    EXPECT_EQ(qc.maxComponents, 1);
    EXPECT_LE(qc.endPoseOverlapFraction, qa.endPoseOverlapFraction);
    std::printf("confined at 64: %zu -> %zu of %zu voxels in another bone's region; end-pose overlap %.4f -> %.4f; silhouettes %.3f -> %.3f\n",
                before, after, one.kept.size(), qa.endPoseOverlapFraction, qc.endPoseOverlapFraction,
                0.5 * (qa.silhouette.front + qa.silhouette.side), 0.5 * (qc.silhouette.front + qc.silhouette.side));
}

// The toy has no head bone, and its arms start at the chest inside the body. By the nearest
// bone, the head's left half lies nearer the left arm's line than the body's, so the arms'
// parts filled the head and the toy had no arms. Measured from each bone's thickened
// surface, the head goes to the thick body, while the arm and the leg keep their own.
TEST(Refine, ThickBonesKeepTheirFlesh) {
    Scene s = io::readScene((std::filesystem::path(TRANSFORMABLE_SOURCE_DIR) / "scenes" / "cylinder-toy" / "scene.json").string());
    s.resolution = 64;
    const PreparedScene scene = prepareScene(s);
    ASSERT_TRUE(scene.hasTarget());
    const Skeleton& T = scene.prepared.target;
    const std::vector<int> bones = realBones(T);
    auto part = [&](const std::string& bone) {
        return size_t(std::find(bones.begin(), bones.end(), T.boneIndex(bone)) - bones.begin());
    };
    auto at = [&](const std::string& joint) { return T.joints[size_t(T.jointIndex(joint))].position; };
    const Vec3 pelvis = at("pelvis"), chest = at("chest"), hand = at("hand.L"), hip = at("hip.L"), foot = at("foot.L");
    const Vec3 up = glm::normalize(chest - pelvis), out = glm::normalize(hand - chest);
    const double body = glm::length(chest - pelvis);  // 0.195 in the toy's own units
    // In the toy's units: the head spans 0.025 to 0.14 above the chest, radius 0.055.
    const Vec3 head = chest + (0.085 / 0.195) * body * up + (0.03 / 0.195) * body * out;
    const Vec3 arm = chest + 0.75 * (hand - chest), leg = foot + 0.3 * (hip - foot);
    const Solid& target = scene.target.solid;
    for (const Vec3& p : {head, arm, leg}) EXPECT_GE(internal::sampleFixed(target, p.x, p.y, p.z), kFullOccupancy / 2);
    const double h = scene.source.solid.lattice.h;
    auto regionAt = [](const internal::TargetField& f, const Vec3& p) {
        const long long c = internal::voxelAt(f.grid, p.x, p.y, p.z);
        return c < 0 ? size_t(255) : size_t(f.region[size_t(c)]);
    };
    const double thickness = refineOptionsFor(RefinePreset::Place, 1.0).regionThickness;  // the place preset's
    ASSERT_GT(thickness, 0.0);
    const internal::TargetField nearest = internal::makeTargetField(h, &target, T, bones, 0.25, 0.0);
    const internal::TargetField thick = internal::makeTargetField(h, &target, T, bones, 0.25, thickness);
    EXPECT_EQ(regionAt(nearest, head), part("arm.L"));  // what went wrong
    EXPECT_EQ(regionAt(thick, head), part("body"));
    for (const internal::TargetField* f : {&nearest, &thick}) {
        EXPECT_EQ(regionAt(*f, arm), part("arm.L"));
        EXPECT_EQ(regionAt(*f, leg), part("leg.L"));
    }
    EXPECT_EQ(nearest.outside, thick.outside);  // the distance to the target does not change
    // Over the whole head (the target's voxels from 0.05 to 0.13 above the chest, all head):
    // almost all of it is the body's.
    size_t inHead = 0, bodys = 0;
    for (size_t c = 0; c < thick.grid.count(); ++c) {
        if (thick.outside[c] > 0.0f) continue;
        const auto ijk = thick.grid.ijk(c);
        const Vec3 p = thick.grid.centre(ijk[0], ijk[1], ijk[2]);
        const double above = glm::dot(p - chest, up) / body;
        if (above < 0.05 / 0.195 || above > 0.13 / 0.195) continue;
        ++inHead;
        if (thick.region[c] == part("body")) ++bodys;
    }
    ASSERT_GT(inHead, 50u);
    EXPECT_GE(double(bodys), 0.95 * double(inHead)) << bodys << " of " << inHead << " head voxels the body's";
}

// The target field against its definition, by brute force: the depth that thickens the
// bones is found within the target's box and a ring of one voxel (a nearer outside voxel
// beyond the ring has one at most as far on it), and the pixels are computed, not stored.
namespace {

void expectFieldAsDefined(const Solid& target, const Skeleton& T, double h, const Vec3& leftRight, const Vec3& up) {
    const std::vector<int> bones = realBones(T);
    const double thickness = 1.0;
    internal::TargetField f = internal::makeTargetField(h, &target, T, bones, 0.25, thickness);
    const VoxelLattice& G = f.grid;
    // The box of the voxels inside, and the distances.
    std::vector<float> feature(G.count(), internal::kFarSquared), depth(G.count(), internal::kFarSquared);
    int lo[3] = {1 << 30, 1 << 30, 1 << 30}, hi[3] = {-1, -1, -1};
    for (size_t c = 0; c < G.count(); ++c) {
        const auto q = G.ijk(c);
        const Vec3 p = G.centre(q[0], q[1], q[2]);
        if (internal::sampleFixed(target, p.x, p.y, p.z) < (kFullOccupancy + 1) / 2) {
            depth[c] = 0.0f;
            continue;
        }
        feature[c] = 0.0f;
        for (int a = 0; a < 3; ++a) {
            lo[a] = std::min(lo[a], q[size_t(a)]);
            hi[a] = std::max(hi[a], q[size_t(a)]);
        }
    }
    ASSERT_GT(hi[0], lo[0]);
    for (int a = 0; a < 3; ++a) {
        EXPECT_EQ(f.insideLo[a], lo[a]);
        EXPECT_EQ(f.insideHi[a], hi[a]);
        EXPECT_GT(lo[a], 0);  // the margin holds outside voxels on every side
    }
    internal::squaredDistanceTransform(feature, G.nx, G.ny, G.nz);
    internal::squaredDistanceTransform(depth, G.nx, G.ny, G.nz);
    for (size_t c = 0; c < G.count(); ++c) ASSERT_EQ(f.outside[c], std::sqrt(feature[c])) << c;
    // Each voxel's region: the bone whose surface, thickened by the median depth of nine
    // samples along its middle half, is nearest, by the depth over the whole lattice.
    std::vector<double> thick;
    std::vector<std::pair<Vec3, Vec3>> seg;
    for (int b : bones) {
        const Bone& bone = T.bones[size_t(b)];
        seg.push_back({T.joints[size_t(bone.from)].position, T.joints[size_t(bone.to)].position});
        std::vector<double> samples;
        for (int k = 0; k < 9; ++k) {
            const Vec3 p = seg.back().first + (0.25 + 0.5 * k / 8.0) * (seg.back().second - seg.back().first);
            const long long c = internal::voxelAt(G, p.x, p.y, p.z);
            samples.push_back(c < 0 ? 0.0 : h * std::sqrt(double(depth[size_t(c)])));
        }
        std::nth_element(samples.begin(), samples.begin() + 4, samples.end());
        thick.push_back(thickness * samples[4]);
    }
    EXPECT_GE(*std::max_element(thick.begin(), thick.end()), h);  // the thickness does something
    size_t differ = 0;
    for (size_t c = 0; c < G.count(); c += 7) {
        const auto q = G.ijk(c);
        const Vec3 p = G.centre(q[0], q[1], q[2]);
        double best = std::numeric_limits<double>::infinity();
        size_t nearest = 0;
        for (size_t b = 0; b < seg.size(); ++b) {
            const Vec3 d = seg[b].second - seg[b].first;
            const double t = std::clamp(glm::dot(p - seg[b].first, d) / glm::dot(d, d), 0.0, 1.0);
            const double e = glm::length(p - seg[b].first - t * d) - thick[b];
            if (e < best) {
                best = e;
                nearest = b;
            }
        }
        differ += f.region[c] != nearest;
    }
    EXPECT_EQ(differ, 0u);
    // The pixels: every voxel inside shows in both silhouettes, `missed` counts the views
    // whose silhouette misses a voxel's pixel, and a step along the figure's front axis (the
    // figures' axes are the lattice's) keeps the front pixel and moves the side one.
    internal::addSilhouettes(f, leftRight, up);
    const Vec3 front = glm::cross(glm::normalize(leftRight), up);
    int frontAxis = -1;
    for (int a = 0; a < 3; ++a)
        if (std::abs(std::abs(front[a]) - 1.0) < 1e-9) frontAxis = a;
    ASSERT_GE(frontAxis, 0);
    const int step[3] = {frontAxis == 0, frontAxis == 1, frontAxis == 2};
    size_t checked = 0;
    for (int k = 0; k + 1 < G.nz; ++k)
        for (int j = 0; j + 1 < G.ny; ++j)
            for (int i = 0; i + 1 < G.nx; ++i) {
                const size_t c = G.index(i, j, k);
                int32_t px[2], next[2];
                f.pixelsOf(i, j, k, px);
                ASSERT_GE(px[0], 0);
                ASSERT_LT(size_t(px[0]), f.silhouette[0].size());
                ASSERT_LT(size_t(px[1]), f.silhouette[1].size());
                if (f.outside[c] == 0.0f) {
                    EXPECT_TRUE(f.silhouette[0][size_t(px[0])] && f.silhouette[1][size_t(px[1])]);
                }
                ASSERT_EQ(int(f.missed[c]), int(!f.silhouette[0][size_t(px[0])]) + int(!f.silhouette[1][size_t(px[1])]));
                f.pixelsOf(i + step[0], j + step[1], k + step[2], next);
                ASSERT_EQ(next[0], px[0]);
                ASSERT_NE(next[1], px[1]);
                ++checked;
            }
    EXPECT_GT(checked, 1000u);
}

}  // namespace

class TargetFieldOf : public ::testing::TestWithParam<std::string> {};

TEST_P(TargetFieldOf, MatchesItsDefinition) {
    Scene s = io::readScene((std::filesystem::path(TRANSFORMABLE_SOURCE_DIR) / "scenes" / GetParam() / "scene.json").string());
    s.resolution = 40;
    const PreparedScene scene = prepareScene(s);
    ASSERT_TRUE(scene.hasTarget());
    expectFieldAsDefined(scene.target.solid, scene.prepared.target, scene.source.solid.lattice.h, scene.prepared.plane.normal,
                         Vec3(0.0, 1.0, 0.0));
}

INSTANTIATE_TEST_SUITE_P(PaperScenes, TargetFieldOf, ::testing::Values("cylinder-toy", "board-chair"));

// A slab whose every face is its box's, with one bone near its bottom face and one in its
// middle: their depths are measured across the faces, to the ring.
TEST(TargetField, DepthReachesPastTheTargetsBox) {
    VoxelizeOptions o;
    o.resolution = 40;
    const Solid slab = voxelize(shapes::box(Vec3(0.0), Vec3(1.0, 1.0, 0.3)), o).solid;
    Skeleton T;
    for (const Vec3& p : {Vec3(0.2, 0.25, 0.04), Vec3(0.8, 0.25, 0.04), Vec3(0.2, 0.75, 0.15), Vec3(0.8, 0.75, 0.15)})
        T.joints.push_back(Joint{"j" + std::to_string(T.joints.size()), p});
    T.bones.push_back(Bone{"near", 0, 1});
    T.bones.push_back(Bone{"middle", 2, 3});
    T.root = 0;
    expectFieldAsDefined(slab, T, slab.lattice.h, Vec3(1.0, 0.0, 0.0), Vec3(0.0, 1.0, 0.0));
}

TEST(Refine, PresetsParse) {
    EXPECT_EQ(parseRefinePreset("place"), RefinePreset::Place);
    EXPECT_EQ(parseRefinePreset("none"), RefinePreset::None);
    EXPECT_THROW(parseRefinePreset("anneal"), std::invalid_argument);
    const RefineOptions o = refineOptionsFor(RefinePreset::Place, 2.0);
    EXPECT_TRUE(o.placeParts && o.latticeAligned && o.fitTransforms);
    EXPECT_EQ(o.hollowVoxels, 2.0);
    EXPECT_EQ(refineOptionsFor(RefinePreset::None, 3.0).method, RefineMethod::None);
}
