#include "Shapes.h"
#include "TestUtil.h"
#include "transformable/Error.h"
#include "transformable/ExtractParts.h"
#include "transformable/Pipeline.h"
#include "transformable/Refine.h"
#include "transformable/Segment.h"
#include "transformable/io/SceneIO.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <tbb/global_control.h>

#include <limits>

#include <random>

using namespace transformable;
namespace fs = std::filesystem;

namespace {

const fs::path kScenes = fs::path(TRANSFORMABLE_SOURCE_DIR) / "scenes";

std::unique_ptr<PreparedScene> setup(const std::string& scene, long long resolution) {
    Scene sc = io::readScene((kScenes / scene / "scene.json").string());
    sc.resolution = resolution;
    return std::make_unique<PreparedScene>(prepareScene(sc));
}

double bruteHausdorff(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
    double h = 0;
    for (const auto& p : a) {
        double m = 1e300;
        for (const auto& q : b) m = std::min(m, glm::length(p - q));
        h = std::max(h, m);
    }
    for (const auto& q : b) {
        double m = 1e300;
        for (const auto& p : a) m = std::min(m, glm::length(p - q));
        h = std::max(h, m);
    }
    return h;
}

// The same in float, as the search computes each squared distance: it must agree bit for bit.
double floatHausdorff(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
    auto directed = [](const std::vector<Vec3>& p, const std::vector<Vec3>& q) {
        float h = 0.0f;
        for (const auto& u : p) {
            float m = std::numeric_limits<float>::infinity();
            for (const auto& w : q) {
                const float dx = float(w.x) - float(u.x), dy = float(w.y) - float(u.y), dz = float(w.z) - float(u.z);
                m = std::min(m, dx * dx + dy * dy + dz * dz);
            }
            h = std::max(h, m);
        }
        return h;
    };
    if (a.empty() || b.empty()) return 0.0;
    return std::sqrt(double(std::max(directed(a, b), directed(b, a))));
}

}  // namespace

TEST(Objective, HausdorffIsExact) {
    std::mt19937 rng(4);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int trial = 0; trial < 12; ++trial) {
        std::vector<Vec3> a, b;
        const int na = 1 + trial * 97, nb = 3 + trial * 61;
        const Vec3 shift(0.3 * (trial % 4), 0.0, 0.1 * trial);
        for (int i = 0; i < na; ++i) a.emplace_back(u(rng), u(rng) * 0.5, u(rng));
        for (int i = 0; i < nb; ++i) b.push_back(Vec3(u(rng), u(rng), u(rng) * 0.2) + shift);
        EXPECT_NEAR(hausdorff(makePointCloud(a), makePointCloud(b)), bruteHausdorff(a, b), 1e-5) << trial;
        EXPECT_EQ(hausdorff(makePointCloud(a), makePointCloud(b)), floatHausdorff(a, b)) << trial;
    }
    // Lattice-ordered shells, as the objective passes them: the search walks them in this
    // order and tries the previous point's neighbour first.
    for (int trial = 0; trial < 4; ++trial) {
        std::vector<Vec3> a, b;
        for (int k = -12; k <= 12; ++k)
            for (int j = -12; j <= 12; ++j)
                for (int i = -12; i <= 12; ++i) {
                    const Vec3 p(i, j, k);
                    const double r = glm::length(p);
                    if (r <= 10.0 && r > 9.0) a.push_back(0.1 * p);
                    if (std::abs(p.x) <= 6 && std::abs(p.y) <= 3 + trial && std::abs(p.z) <= 8 &&
                        (std::abs(p.x) == 6 || std::abs(p.y) == 3 + trial || std::abs(p.z) == 8))
                        b.push_back(0.1 * p + Vec3(0.4 * trial, -0.2 * trial, 0.1));
                }
        EXPECT_NEAR(hausdorff(makePointCloud(a), makePointCloud(b)), bruteHausdorff(a, b), 1e-5) << "shell " << trial;
        EXPECT_EQ(hausdorff(makePointCloud(a), makePointCloud(b)), floatHausdorff(a, b)) << "shell " << trial;
    }
    // Clustered clouds (most cells empty, the nearest point far away, ties on a lattice).
    for (int trial = 0; trial < 6; ++trial) {
        std::vector<Vec3> a, b;
        for (int c = 0; c < 5; ++c) {
            const Vec3 centre(u(rng) * 10.0, u(rng) * 3.0, u(rng) * 6.0);
            for (int i = 0; i < 150 + 40 * trial; ++i) a.push_back(centre + 0.1 * Vec3(u(rng), u(rng), u(rng)));
            for (int i = 0; i < 90 + 70 * trial; ++i)
                b.push_back(centre + Vec3(1.0 + trial, 0.0, 0.0) + 0.05 * Vec3(int(u(rng) * 8), int(u(rng) * 8), 0));
        }
        EXPECT_EQ(hausdorff(makePointCloud(a), makePointCloud(b)), floatHausdorff(a, b)) << "clusters " << trial;
    }
    EXPECT_EQ(hausdorff(makePointCloud({}), makePointCloud({Vec3(1.0)})), 0.0);
    EXPECT_EQ(parseTerms("q2, Q5", "--without"), unsigned(TermQ2 | TermQ5));
    EXPECT_THROW(parseTerms("Q8", "--without"), InputError);
}

TEST(Annealing, TemperatureAndAcceptanceFollowThePaper) {
    using namespace internal;
    // Paper 4.2: at temperature 0.7 and delta 0.5 the transition probability is about 0.5.
    EXPECT_NEAR(acceptanceProbability(1.5, 1.0, 0.7), std::exp(-0.5 / 0.7), 1e-12);
    EXPECT_EQ(acceptanceProbability(0.9, 1.0, 0.7), 1.0);               // a new minimum
    EXPECT_EQ(acceptanceProbability(1.2, 1.0, 0.0), 0.0);               // cold: never worse
    EXPECT_NEAR(acceptanceProbability(9.0, 1.0, 0.5), std::exp(-1.0 / 0.5), 1e-12);  // delta capped at 1
    EXPECT_NEAR(nextTemperature(0.7, false, 1000), 0.7 - 0.007, 1e-12);
    EXPECT_NEAR(nextTemperature(0.7, true, 1000), 0.7 - 0.007 + 0.07, 1e-12);
    EXPECT_EQ(nextTemperature(0.001, false, 1000), 0.0);
    for (uint64_t d : {uint64_t(0), ~uint64_t(0), uint64_t(12345)}) {
        EXPECT_GE(uniform01(d), 0.0);
        EXPECT_LT(uniform01(d), 1.0);
    }
}

TEST(Segment, PaperScenesImproveAndPartitionWithSymmetricSkeletons) {
    for (const char* scene : {"board-chair", "cylinder-toy", "car-robot"}) {
        SCOPED_TRACE(scene);
        const auto s = setup(scene, 40);
        const SegmentResult r = segment(s->segmentInput(), SegmentOptions{});  // Imax = 4000
        EXPECT_LT(r.terms.total(), r.initialEnergy);
        EXPECT_NEAR(r.quality.partsVolumeFraction, 1.0, 0.01);
        ASSERT_EQ(r.labeling.labels(), s->prepared.target.realBoneCount());
        for (size_t i = 0; i < r.labeling.labels(); ++i) EXPECT_GT(r.labeling.weight[i], 0u) << "part " << i;
        const Plane& plane = s->prepared.plane;
        for (const Joint& j : r.skeleton.joints) {
            EXPECT_TRUE(s->prepared.sourceBounds.contains(j.position, 1e-9)) << j.name;
            if (j.symmetry == Symmetry::Central) {
                EXPECT_NEAR(plane.signedDistance(j.position), 0.0, 1e-9) << j.name;
            } else {
                EXPECT_LT(glm::length(plane.mirror(j.position) - r.skeleton.joints[size_t(j.mirror)].position), 1e-9);
            }
        }
        EXPECT_EQ(r.history.size(), size_t(r.iterations) + 1);
        EXPECT_DOUBLE_EQ(r.history.back().best, r.terms.total());
    }
}

TEST(Segment, SameSeedSameResultOnOneAndTwoThreads) {
    const auto s = setup("car-robot", 40);
    SegmentOptions o;
    o.maxIterations = 300;
    o.seed = 7;
    auto run = [&](int threads) {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, size_t(threads));
        return segment(s->segmentInput(), o);
    };
    const SegmentResult one = run(1), two = run(2);
    EXPECT_EQ(one.terms.q1, two.terms.q1);
    EXPECT_EQ(one.terms.q2, two.terms.q2);
    EXPECT_EQ(one.terms.q3, two.terms.q3);
    EXPECT_EQ(one.terms.q4, two.terms.q4);
    EXPECT_EQ(one.terms.q5, two.terms.q5);
    EXPECT_EQ(one.labeling.weight, two.labeling.weight);
    EXPECT_EQ(one.iterations, two.iterations);
    o.seed = 8;
    EXPECT_NE(segment(s->segmentInput(), o).history[5].candidate, one.history[5].candidate);
}

TEST(Segment, TermsLeftOutAreZeroAndNaiveGivesEveryBoneABlock) {
    const auto s = setup("cylinder-toy", 40);
    SegmentOptions o;
    o.maxIterations = 50;
    o.objective.terms = AllTerms & ~(TermQ2 | TermQ5);
    const SegmentResult r = segment(s->segmentInput(), o);
    EXPECT_EQ(r.terms.q2, 0.0);
    EXPECT_EQ(r.terms.q5, 0.0);
    EXPECT_GT(r.terms.q1, 0.0);
    SegmentOptions n;
    n.method = SegmentMethod::Naive;
    const SegmentResult v = segment(s->segmentInput(), n);
    EXPECT_EQ(v.iterations, 0);
    EXPECT_NEAR(v.quality.partsVolumeFraction, 1.0, 1e-12);
    for (size_t i = 0; i < v.labeling.labels(); ++i) EXPECT_GT(v.labeling.weight[i], 0u);
}

// Fig. 8c in the paper's own volume mode: with bounding boxes, leaving Q2 out raises the
// self-collision (means over seeds 1 to 6). With exact volumes and the paper's weights it
// does not (docs/results.md, the seed study): exact overlaps are 16 to 170 times smaller.
TEST(Segment, DroppingQ2RaisesSelfCollisionWithThePapersBoundingBoxes) {
    for (const char* scene : {"car-robot", "cylinder-toy"}) {
        SCOPED_TRACE(scene);
        const auto s = setup(scene, 48);
        double with = 0.0, without = 0.0;
        for (uint64_t seed = 1; seed <= 6; ++seed) {
            SegmentOptions o;
            o.seed = seed;
            o.objective.weights = s->scene.weights;
            o.objective.volume = VolumeMode::BoundingBox;
            with += segment(s->segmentInput(), o).quality.selfCollisionFraction / 6.0;
            o.objective.terms = AllTerms & ~TermQ2;
            without += segment(s->segmentInput(), o).quality.selfCollisionFraction / 6.0;
        }
        EXPECT_GT(without, with);
    }
}

TEST(ExtractParts, ClosedMeshesAKerfApart) {
    const auto s = setup("car-robot", 48);
    const SegmentResult r = segment(s->segmentInput(), SegmentOptions{});
    Objective obj(s->source.solid, &s->target.solid, s->prepared.target, s->prepared.plane, s->prepared.ds, {});
    const std::vector<Site> st = obj.sites(r.skeleton);
    const PartExtraction parts = extractParts(s->source.solid, r.labeling, &st, ExtractOptions{1.0, 3});
    ASSERT_EQ(parts.meshes.size(), r.labeling.labels());
    double sum = 0.0;
    std::vector<Solid> solids;
    for (size_t p = 0; p < parts.meshes.size(); ++p) {
        const TriangleMesh& m = parts.meshes[p];
        SCOPED_TRACE("part " + std::to_string(p) + ", volume " + std::to_string(r.labeling.volume(p, s->source.solid)));
        const MeshDiagnostics d = diagnose(m);
        EXPECT_TRUE(d.closed);
        EXPECT_TRUE(d.consistentlyOriented);
        EXPECT_GT(d.signedVolume, 0.0);
        sum += d.signedVolume;
        VoxelizeOptions fine;
        fine.voxelSize = s->source.solid.lattice.h / 2;  // finer than the kerf
        fine.alignToGiven = true;
        fine.alignTo = s->source.solid.lattice.origin;
        solids.push_back(voxelize(m, fine).solid);
    }
    EXPECT_LT(sum, s->source.solid.volume());
    EXPECT_GT(sum, 0.8 * s->source.solid.volume());
    // In the source pose no two part meshes overlap (at the fine lattice's resolution).
    for (size_t i = 0; i < solids.size(); ++i)
        for (size_t j = i + 1; j < solids.size(); ++j)
            EXPECT_LT(overlap(solids[i], solids[j]).intersection, 1e-3 * solids[i].volume()) << i << " " << j;
}

// A part of one voxel on the surface, between the voxels of another part: cut a kerf short of
// them, a sliver of no volume is left, so it is meshed as its voxel's cube: a closed mesh of
// the voxel's volume, inside that voxel. The other part keeps its cut surface.
TEST(ExtractParts, APartThinnerThanTheKerfKeepsItsVoxelsCube) {
    VoxelizeOptions vo;
    vo.voxelSize = 0.1;
    vo.alignToGiven = true;
    vo.alignTo = Vec3(0.05);  // voxel centres at 0.05 + 0.1 k: the box is 8 x 4 x 4 whole voxels
    const Solid s = voxelize(shapes::box(Vec3(0.0), Vec3(0.8, 0.4, 0.4)), vo).solid;
    Labeling lab;
    lab.label.assign(s.size(), 0);
    const Vec3 single(0.45, 0.35, 0.25);  // a voxel centre on the box's top face
    size_t marked = 0;
    for (size_t v = 0; v < s.size(); ++v)
        if (glm::length(Vec3(s.x[v], s.y[v], s.z[v]) - single) < 0.01) {
            lab.label[v] = 1;
            ++marked;
        }
    ASSERT_EQ(marked, 1u);
    recountLabeling(s, lab, 2);
    const PartExtraction parts = extractParts(s, lab, ExtractOptions{1.0, 3});
    ASSERT_EQ(parts.meshes.size(), 2u);
    for (size_t p = 0; p < 2; ++p) {
        SCOPED_TRACE("part " + std::to_string(p));
        const MeshDiagnostics d = diagnose(parts.meshes[p]);
        EXPECT_TRUE(d.closed);
        EXPECT_TRUE(d.consistentlyOriented);
        EXPECT_GT(d.signedVolume, 0.0);
    }
    const double voxel = 0.1 * 0.1 * 0.1;
    const MeshDiagnostics one = diagnose(parts.meshes[1]);
    EXPECT_NEAR(one.signedVolume, voxel, 1e-6 * voxel) << parts.meshes[1].triangles.size() << " triangles";
    const Box3 b = parts.meshes[1].bounds();
    EXPECT_GE(b.min.x, single.x - 0.0501);
    EXPECT_LE(b.max.x, single.x + 0.0501);
    EXPECT_GE(b.min.y, single.y - 0.0501);
    EXPECT_LE(b.max.y, single.y + 0.0501);
    EXPECT_GT(diagnose(parts.meshes[0]).signedVolume, 0.6 * s.volume());
}

TEST(Cli, SegmentWritesItsOutputsAndRefusesToOverwrite) {
    const fs::path dir = testutil::tempDir("segment");
    const std::string out = (dir / "out").string();
    const std::string cmd = std::string(TRANSFORMABLE_CLI) + " segment " + (kScenes / "board-chair" / "scene.json").string() +
                            " --out " + out + " --iterations 60 --resolution 32 --quiet";
    const testutil::Run r = testutil::run(cmd);
    ASSERT_EQ(r.status, 0) << r.err;
    for (const char* f : {"report.json", "skeleton.json", "energy.csv", "parts.vdb", "parts/seat.obj", "parts/leg_front.L.obj",
                          "silhouettes.png"})
        EXPECT_TRUE(fs::exists(fs::path(out) / f)) << f;
    const auto report = nlohmann::json::parse(testutil::readFile(fs::path(out) / "report.json"));
    for (const char* k : {"Q1", "Q2", "Q3", "Q4", "Q5", "total"}) EXPECT_TRUE(report["objective"].contains(k)) << k;
    for (const char* k : {"method", "volume", "parts", "iterations", "seconds", "seconds_per_iteration", "initial_energy"})
        EXPECT_TRUE(report["segmentation"].contains(k)) << k;
    for (const char* k : {"target_iou", "self_collision_fraction", "parts_volume_fraction"})
        EXPECT_TRUE(report["quality"].contains(k)) << k;
    EXPECT_EQ(report["segmentation"]["parts"], 6);
    const std::string csv = testutil::readFile(fs::path(out) / "energy.csv");
    EXPECT_EQ(csv.rfind("iteration,energy,best,temperature,accepted", 0), 0u);
    // An existing folder is kept unless --force; no partial folder is left beside it.
    const testutil::Run again = testutil::run(cmd);
    EXPECT_EQ(again.status, 2);
    EXPECT_NE(again.err.find("--force"), std::string::npos);
    EXPECT_EQ(testutil::run(cmd + " --force").status, 0);
    size_t entries = 0;
    for (const auto& e : fs::directory_iterator(dir)) {
        (void)e;
        ++entries;
    }
    EXPECT_EQ(entries, 1u);
    fs::remove_all(dir);
}

// --target-scale sizes the figure: the report records it, and the scale applied is that many
// times the one `prepare` gives the scene as written.
TEST(Cli, TargetScaleSizesTheFigure) {
    const fs::path dir = testutil::tempDir("target-scale");
    const std::string scene = (kScenes / "board-chair" / "scene.json").string();
    const testutil::Run p = testutil::run(std::string(TRANSFORMABLE_CLI) + " prepare " + scene + " --json");
    ASSERT_EQ(p.status, 0) << p.err;
    const double plain = nlohmann::json::parse(p.out)["scale"].get<double>();
    const std::string out = (dir / "out").string();
    const testutil::Run r = testutil::run(std::string(TRANSFORMABLE_CLI) + " segment " + scene + " --out " + out +
                                          " --iterations 20 --resolution 32 --refine none --target-scale 1.5 --quiet");
    ASSERT_EQ(r.status, 0) << r.err;
    const auto report = nlohmann::json::parse(testutil::readFile(fs::path(out) / "report.json"));
    EXPECT_DOUBLE_EQ(report["scene"]["target"]["scale"].get<double>(), 1.5);
    EXPECT_NEAR(report["inputs"]["scale"].get<double>(), 1.5 * plain, 1e-12 * plain);
    const testutil::Run bad = testutil::run(std::string(TRANSFORMABLE_CLI) + " segment " + scene + " --out " + out +
                                            "2 --target-scale 0 --quiet");
    EXPECT_EQ(bad.status, 2);
    EXPECT_FALSE(fs::exists(out + "2"));
    // fit: every size of the search is in the report, and the best-scoring one is the scene's.
    const testutil::Run fit = testutil::run(std::string(TRANSFORMABLE_CLI) + " segment " + scene + " --out " + out +
                                            "3 --iterations 20 --resolution 32 --target-scale fit --quiet");
    ASSERT_EQ(fit.status, 0) << fit.err;
    const auto fitted = nlohmann::json::parse(testutil::readFile(fs::path(out + "3") / "report.json"));
    const auto& tried = fitted["target_scale"]["tried"];
    ASSERT_EQ(tried.size(), kFitScales.size());
    size_t best = 0;
    for (size_t i = 0; i < tried.size(); ++i)
        if (tried[i]["score"].get<double>() > tried[best]["score"].get<double>()) best = i;
    const double chosen = tried[best]["scale"].get<double>();
    EXPECT_DOUBLE_EQ(fitted["target_scale"]["chosen"].get<double>(), chosen);
    EXPECT_DOUBLE_EQ(fitted["scene"]["target"]["scale"].get<double>(), chosen);
    EXPECT_NEAR(fitted["inputs"]["scale"].get<double>(), chosen * plain, 1e-12 * plain);
    fs::remove_all(dir);
}

// Q7 is 0 where the transformed parts' silhouettes are the target's and grows as they part.
TEST(Objective, SilhouetteTermSeesTheTarget) {
    VoxelizeOptions vo;
    vo.resolution = 32;
    const Solid cube = voxelize(shapes::box(Vec3(0.0), Vec3(1.0)), vo).solid;
    const Solid target = voxelizeLike(shapes::box(Vec3(0.0), Vec3(1.0)), cube).solid;
    Skeleton t;
    t.joints = {{"a", Vec3(0.5, 0.1, 0.5), Symmetry::Central, -1}, {"b", Vec3(0.5, 0.9, 0.5), Symmetry::Central, -1}};
    t.bones = {{"spine", 0, 1, false}};
    t.root = 0;
    ObjectiveOptions oo;
    oo.terms = TermQ7;
    oo.weights.w7 = 1.0;
    Objective objective(cube, &target, t, Plane{Vec3(0.5, 0.5, 0.5), Vec3(1, 0, 0)}, 1.0, oo);
    Labeling lab;
    labelVoronoi(cube, {Site{Vec3(0.5), Vec3(0.5)}}, lab);
    const std::vector<RigidTransform> still = {RigidTransform{}};
    EXPECT_LT(objective.evaluate(t, lab, &still).q7, 5.0);  // the images' pixel rounding only
    RigidTransform away;
    away.translation = Vec3(0.0, 0.5, 0.0);  // half out of the target: about a third of IoU lost
    const std::vector<RigidTransform> moved = {away};
    EXPECT_GT(objective.evaluate(t, lab, &moved).q7, 25.0);
}

namespace {

// A random walk of skeletons as the annealer makes them: mostly one joint (with its mirror
// partner) moved, sometimes every joint, sometimes none.
Skeleton randomMove(const Skeleton& from, const PrepareResult& p, std::mt19937_64& rng) {
    std::normal_distribution<double> g(0.0, 0.05 * p.ds);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    Skeleton s = from;
    const double kind = u(rng);
    if (kind < 0.05) return s;
    const size_t pick = size_t(u(rng) * double(s.joints.size())) % s.joints.size();
    for (size_t k = 0; k < s.joints.size(); ++k) {
        Joint& j = s.joints[k];
        if (j.symmetry == Symmetry::Right || (kind >= 0.15 && k != pick)) continue;
        j.position = glm::clamp(j.position + Vec3(g(rng), g(rng), g(rng)), p.sourceBounds.min, p.sourceBounds.max);
        if (j.symmetry == Symmetry::Central) j.position = p.plane.project(j.position);
        else s.joints[size_t(j.mirror)].position = p.plane.mirror(j.position);
    }
    return s;
}

void expectSameTerms(const ObjectiveTerms& a, const ObjectiveTerms& b, const std::string& what) {
    EXPECT_EQ(a.q1, b.q1) << what;
    EXPECT_EQ(a.q2, b.q2) << what;
    EXPECT_EQ(a.q3, b.q3) << what;
    EXPECT_EQ(a.q4, b.q4) << what;
    EXPECT_EQ(a.q5, b.q5) << what;
    EXPECT_EQ(a.q6, b.q6) << what;
    EXPECT_EQ(a.q7, b.q7) << what;
}

void expectSameLabeling(const Labeling& a, const Labeling& b, const std::string& what) {
    ASSERT_EQ(a.label, b.label) << what;
    ASSERT_EQ(a.weight, b.weight) << what;
    ASSERT_EQ(a.bounds.size(), b.bounds.size()) << what;
    for (size_t i = 0; i < a.bounds.size(); ++i) {
        EXPECT_EQ(a.bounds[i].min, b.bounds[i].min) << what;
        EXPECT_EQ(a.bounds[i].max, b.bounds[i].max) << what;
    }
    ASSERT_EQ(a.dense, b.dense) << what;
}

}  // namespace

// Issue 15: the incremental evaluation gives every term, bit for bit, and the labeling the
// full evaluation gives, over random move sequences with accepted and rejected moves, on
// car-robot (a target model) and truck-humanoid (capsules only), with the paper's and the
// design weights (Q6, Q7), on 1 and 2 threads.
TEST(Objective, IncrementalEqualsFullOverRandomMoves) {
    struct Case {
        std::string scene;
        WeightProfile weights;
        uint64_t seed;
        int threads;
    };
    const std::vector<Case> cases = {{"car-robot", WeightProfile::Paper, 1, 2},
                                     {"car-robot", WeightProfile::Design, 2, 1},
                                     {"truck-humanoid", WeightProfile::Paper, 3, 2}};
    for (const Case& c : cases) {
        tbb::global_control threads(tbb::global_control::max_allowed_parallelism, size_t(c.threads));
        const auto ps = setup(c.scene, 48);
        const SegmentInput in = ps->segmentInput();
        ObjectiveOptions full = segmentOptionsFor(ps->scene, 1).objective;
        full.weights = weightsFor(c.weights);
        full.weights.w7 = c.weights == WeightProfile::Design ? 0.5 : 0.0;
        full.incremental = false;
        ObjectiveOptions inc = full;
        inc.incremental = true;
        Objective a(*in.source, in.target, in.target_skeleton, in.plane, in.ds, full);
        Objective b(*in.source, in.target, in.target_skeleton, in.plane, in.ds, inc);
        std::mt19937_64 rng(c.seed);
        std::vector<Skeleton> accepted = {in.embedded};
        Skeleton current = in.embedded;
        expectSameTerms(a.evaluate(current), b.evaluate(current), c.scene + " start");
        int relabelled = 0;
        for (int step = 0; step < 60; ++step) {
            // Now and then a jump back to an earlier accepted state, as the annealer's last
            // evaluation of its best state does.
            const bool jump = step % 17 == 16;
            const Skeleton candidate = jump ? accepted[size_t(step) % accepted.size()] : randomMove(current, ps->prepared, rng);
            const std::string what = c.scene + " step " + std::to_string(step);
            expectSameTerms(a.evaluate(candidate), b.evaluate(candidate), what);
            expectSameLabeling(a.labeling(), b.labeling(), what);
            if (rng() % 2 == 0) {
                b.accept();
                current = candidate;
                accepted.push_back(candidate);
                ++relabelled;
            }
        }
        EXPECT_GT(relabelled, 10) << c.scene;
        // The annealer's last step: an earlier state's labeling taken out of the kept state
        // equals the full labeling, and the next evaluation builds the state afresh.
        const Skeleton& best = accepted[accepted.size() / 2];
        const ObjectiveTerms fullBest = a.evaluate(best);
        expectSameLabeling(a.labeling(), b.takeLabeling(best), c.scene + " taken");
        expectSameTerms(fullBest, b.evaluate(best), c.scene + " after taking");
        expectSameLabeling(a.labeling(), b.labeling(), c.scene + " after taking");
        // Taken again at the accepted state, with a rejected candidate pending: the kept labeling.
        b.evaluate(randomMove(best, ps->prepared, rng));
        expectSameLabeling(a.labeling(), b.takeLabeling(best), c.scene + " taken at the accepted state");
    }
}
