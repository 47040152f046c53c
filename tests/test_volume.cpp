#include "PartProbes.h"
#include "Shapes.h"
#include "transformable/Volume.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <random>

using namespace transformable;
using shapes::kPi;

namespace {

double relErr(double got, double want) { return std::abs(got - want) / want; }

// B voxelized with A's voxel size on a lattice in phase with A's.
Solid like(const TriangleMesh& m, const Solid& a) { return voxelizeLike(m, a).solid; }

RigidTransform rotZ(double deg, const Vec3& t = Vec3(0.0)) {
    const double r = deg * kPi / 180.0;
    return RigidTransform::fromQuaternion(std::cos(r / 2), 0, 0, std::sin(r / 2), t);
}

}  // namespace

TEST(Volume, BoxIntersectBox) {
    const Solid a = voxelize(shapes::box(Vec3(0.0), Vec3(1.0))).solid;
    const Solid b = like(shapes::box(Vec3(0.5, 0.25, -0.3), Vec3(1.5, 1.25, 0.7)), a);
    const OverlapResult r = overlap(a, b);
    EXPECT_LT(relErr(r.intersection, 0.5 * 0.75 * 0.7), 0.005) << r.intersection;
    EXPECT_LT(relErr(r.difference, 1.0 - 0.5 * 0.75 * 0.7), 0.005) << r.difference;
    // B under a translation: the same as voxelizing the moved box.
    const Solid c = like(shapes::box(Vec3(0.0), Vec3(1.0)), a);
    const OverlapResult t = overlap(a, c, RigidTransform::fromQuaternion(1, 0, 0, 0, Vec3(0.5, 0.25, -0.3)));
    EXPECT_LT(relErr(t.intersection, 0.5 * 0.75 * 0.7), 0.005) << t.intersection;
}

TEST(Volume, SphereCutByBoxIsASphericalCap) {
    const Solid s = voxelize(shapes::sphere(Vec3(0.0), 1.0)).solid;
    const Solid b = like(shapes::box(Vec3(-2, -2, 0.4), Vec3(2, 2, 2)), s);
    const double h = 0.6, cap = kPi * h * h * (3.0 - h) / 3.0;
    EXPECT_LT(relErr(overlap(s, b).intersection, cap), 0.005) << overlap(s, b).intersection << " vs " << cap;
}

TEST(Volume, BoxesRotatedBy45And90Degrees) {
    const Solid a = voxelize(shapes::box(Vec3(-1.0), Vec3(1.0))).solid;
    const Solid b = like(shapes::box(Vec3(-1.0), Vec3(1.0)), a);
    const double octagonPrism = 8.0 * (std::sqrt(2.0) - 1.0) * 2.0;
    const double v45 = overlap(a, b, rotZ(45)).intersection;
    EXPECT_LT(relErr(v45, octagonPrism), 0.005) << v45 << " vs " << octagonPrism;

    const Solid l = voxelize(shapes::box(Vec3(-2, -1, -1), Vec3(2, 1, 1))).solid;
    const Solid m = like(shapes::box(Vec3(-2, -1, -1), Vec3(2, 1, 1)), l);
    const double v90 = overlap(l, m, rotZ(90)).intersection;
    EXPECT_LT(relErr(v90, 8.0), 0.005) << v90;
    EXPECT_LT(relErr(overlap(l, m, rotZ(90)).difference, 8.0), 0.005);
}

TEST(Volume, LabelingPartitionsTheSolid) {
    const Solid s = voxelize(shapes::sphere(Vec3(0.0), 1.0, 128, 64)).solid;
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    std::vector<Site> sites;
    for (int i = 0; i < 10; ++i) {
        const Vec3 p(u(rng), u(rng), u(rng));
        sites.push_back(Site{p, i % 2 ? p : p + Vec3(0.2, 0.1, 0.0)});  // points and segments
    }
    Labeling lab;
    labelVoronoi(s, sites, lab);
    uint64_t total = 0;
    double vol = 0.0;
    for (size_t i = 0; i < lab.labels(); ++i) {
        total += lab.weight[i];
        vol += lab.volume(i, s);
    }
    EXPECT_EQ(total, s.weightSum);
    EXPECT_NEAR(vol, s.volume(), 1e-9 * s.volume());
    // Each voxel's label is its nearest site (checked in double precision, with slack for float ties).
    auto dist = [&](const Site& st, const Vec3& p) {
        const Vec3 d = st.b - st.a;
        const double dd = glm::dot(d, d);
        const double t = dd > 0 ? std::clamp(glm::dot(p - st.a, d) / dd, 0.0, 1.0) : 0.0;
        return glm::length(p - st.a - t * d);
    };
    for (size_t v = 0; v < s.size(); v += 97) {
        const Vec3 p(s.x[v], s.y[v], s.z[v]);
        double best = 1e300;
        for (const Site& st : sites) best = std::min(best, dist(st, p));
        EXPECT_LE(dist(sites[lab.label[v]], p), best + 1e-5);
    }
    // Boxes hold their voxels.
    for (size_t v = 0; v < s.size(); v += 131)
        EXPECT_TRUE(lab.bounds[lab.label[v]].contains(Vec3(s.x[v], s.y[v], s.z[v])));
}

TEST(Volume, PartFiguresOnASplitBox) {
    // Box [0,2]x[0,1]x[0,1] split by two sites into [0,1] and [1,2] cubes.
    const Solid s = voxelize(shapes::box(Vec3(0.0), Vec3(2, 1, 1))).solid;
    Labeling lab;
    labelVoronoi(s, {Site{Vec3(0.5, 0.5, 0.5), Vec3(0.5, 0.5, 0.5)}, Site{Vec3(1.5, 0.5, 0.5), Vec3(1.5, 0.5, 0.5)}}, lab);
    const Solid target = like(shapes::box(Vec3(-0.5, 0, 0), Vec3(0.5, 1, 1)), s);
    PartQuery q;
    q.source = &s;
    q.labeling = &lab;
    q.cylinders = {boneCylinder(Vec3(0, 0.5, 0.5), Vec3(1, 0.5, 0.5)), boneCylinder(Vec3(1, 0.5, 0.5), Vec3(2, 0.5, 0.5))};
    q.transforms = {RigidTransform{}, RigidTransform::fromQuaternion(1, 0, 0, 0, Vec3(-0.6, 0, 0))};
    q.target = &target;
    const PartFigures f = measureParts(q);
    const double cyl = kPi / 36.0;  // r = 1/6, length 1
    for (int i = 0; i < 2; ++i) {
        EXPECT_LT(relErr(f.volume[size_t(i)], 1.0), 0.005);
        EXPECT_LT(relErr(f.inCylinder[size_t(i)], cyl), 0.01) << f.inCylinder[size_t(i)] << " vs " << cyl;
        EXPECT_LT(relErr(f.outCylinder[size_t(i)], 1.0 - cyl), 0.005);
    }
    // Part boundaries are Voronoi cuts sampled at voxel centres: within one voxel layer
    // (h times the unit cross-section).
    const double layer = s.lattice.h;
    EXPECT_NEAR(f.overlap[1], 0.6, layer);  // P0 ∩ (P1 moved by -0.6): [0.4, 1]
    EXPECT_NEAR(f.overlap[2], 0.6, layer);
    EXPECT_EQ(f.overlap[0], 0.0);
    EXPECT_EQ(f.overlap[3], 0.0);
    EXPECT_NEAR(f.inTarget[0], 0.5, layer);  // [0,1] ∩ [-0.5,0.5]
    EXPECT_NEAR(f.inTarget[1], 0.1, layer);  // [0.4,1.4] ∩ [-0.5,0.5]

    // The paper's bounding-box approximation, by hand.
    q.mode = VolumeMode::BoundingBox;
    const PartFigures b = measureParts(q);
    EXPECT_NEAR(b.volume[0], 1.0, 1e-9);
    EXPECT_NEAR(b.inCylinder[0], 1.0 * (1.0 / 3.0) * (1.0 / 3.0), 1e-9);  // box of the cylinder
    EXPECT_NEAR(b.outCylinder[0], 1.0 - 1.0 / 9.0, 1e-9);
    EXPECT_NEAR(b.overlap[1], 0.6, 1e-9);
    EXPECT_NEAR(b.inTarget[0], 0.5, 1e-9);
    EXPECT_NEAR(b.inTarget[1], 0.1, 1e-9);  // [0.4,1.4] ∩ [-0.5,0.5] as boxes
}

TEST(Volume, ResultsDoNotDependOnThreadCount) {
    const Solid s = voxelize(shapes::torus(1.0, 0.4, 128, 64)).solid;
    std::vector<Site> sites;
    std::vector<RigidTransform> T;
    std::vector<Cylinder> C;
    for (int i = 0; i < 8; ++i) {
        const double a = 2 * kPi * i / 8;
        const Vec3 p(std::cos(a), std::sin(a), 0.0);
        sites.push_back(Site{p, p});
        T.push_back(rotZ(20.0 * i, Vec3(0.1 * i, 0, 0)));
        C.push_back(boneCylinder(p, p * 1.3));
    }
    auto run = [&](int threads) {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, size_t(threads));
        Labeling lab;
        labelVoronoi(s, sites, lab);
        PartQuery q;
        q.source = &s;
        q.labeling = &lab;
        q.cylinders = C;
        q.transforms = T;
        q.target = &s;
        return std::make_pair(lab, measureParts(q));
    };
    const auto one = run(1), two = run(2);
    EXPECT_EQ(one.first.label, two.first.label);
    EXPECT_EQ(one.first.weight, two.first.weight);
    EXPECT_EQ(one.second.overlap, two.second.overlap);
    EXPECT_EQ(one.second.inTarget, two.second.inTarget);
    EXPECT_EQ(one.second.inCylinder, two.second.inCylinder);
}

// The exact probes skip chunks of voxels that cannot reach a cylinder or a partner (boxes
// widened by a voxel); every figure must equal the one from probing every voxel, over random
// sites, cylinders and rotated, shifted transforms that make the parts overlap in many ways.
TEST(Volume, CulledProbesEqualProbingEveryVoxel) {
    const Solid s = voxelize(shapes::sphere(Vec3(0.0), 1.0, 64, 32)).solid;
    const Solid target = like(shapes::box(Vec3(-0.8, -0.6, -0.5), Vec3(0.7, 0.9, 0.6)), s);
    std::mt19937 rng(9);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    const double unit = s.lattice.voxelVolume() / kFullOccupancy;
    for (int trial = 0; trial < 6; ++trial) {
        const size_t n = 3 + size_t(trial) % 4;
        std::vector<Site> sites;
        PartQuery q;
        for (size_t i = 0; i < n; ++i) {
            const Vec3 c(0.7 * u(rng), 0.7 * u(rng), 0.7 * u(rng));
            sites.push_back(Site{c, c});
            q.cylinders.push_back(boneCylinder(c, c + 0.5 * Vec3(u(rng), u(rng), u(rng))));
            const Vec3 axis = glm::normalize(Vec3(u(rng), u(rng), u(rng)) + Vec3(0, 0, 1e-3));
            const double angle = kPi * u(rng), sn = std::sin(angle / 2);
            q.transforms.push_back(RigidTransform::fromQuaternion(std::cos(angle / 2), sn * axis.x, sn * axis.y, sn * axis.z,
                                                                  0.4 * Vec3(u(rng), u(rng), u(rng))));
        }
        Labeling lab;
        labelVoronoi(s, sites, lab);
        q.source = &s;
        q.labeling = &lab;
        q.target = &target;
        const PartFigures f = measureParts(q);
        for (size_t i = 0; i < n; ++i) {
            std::vector<float> X, Y, Z;
            std::vector<uint16_t> W;
            for (size_t v = 0; v < s.size(); ++v)
                if (lab.label[v] == i) {
                    X.push_back(s.x[v]);
                    Y.push_back(s.y[v]);
                    Z.push_back(s.z[v]);
                    W.push_back(s.weight[v]);
                }
            uint64_t cyl = 0, in = 0, probes = 0;
            std::vector<uint64_t> pair(n, 0);
            std::vector<int32_t> hit(2048);
            for (size_t c0 = 0; c0 < X.size(); c0 += 2048) {
                const size_t m = std::min<size_t>(2048, X.size() - c0);
                cyl += internal::cylinderWeight(internal::floatCylinder(q.cylinders[i]), &X[c0], &Y[c0], &Z[c0], &W[c0], m);
                in += internal::targetWeight(internal::LatticeMap::of(q.transforms[i], target.lattice), &X[c0], &Y[c0], &Z[c0],
                                             &W[c0], m, target, hit.data());
                for (size_t j = i + 1; j < n; ++j)
                    pair[j] += internal::pairWeight(internal::LatticeMap::of(q.transforms[i].then(q.transforms[j].inverse()), s.lattice),
                                                    &X[c0], &Y[c0], &Z[c0], &W[c0], m, internal::IndexBox::whole(s.lattice), s, lab,
                                                    j, hit.data(), probes);
            }
            EXPECT_EQ(f.inCylinder[i], double(cyl) * unit) << trial << " part " << i;
            EXPECT_EQ(f.inTarget[i], double(in) * unit) << trial << " part " << i;
            for (size_t j = i + 1; j < n; ++j) EXPECT_EQ(f.overlap[i * n + j], double(pair[j]) * unit) << trial << " pair " << i << j;
        }
    }
}
