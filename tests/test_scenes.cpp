// The committed scenes: the paper's three examples with Table 1's sizes, and the real
// truck-humanoid; the generator in tools/ reproduces the committed files exactly.
#include "TestUtil.h"
#include "transformable/Prepare.h"
#include "transformable/io/MeshIO.h"
#include "transformable/io/SceneIO.h"

#include <gtest/gtest.h>

#include <set>
#include <tuple>

using namespace transformable;
namespace fs = std::filesystem;

namespace {

const fs::path kScenes = fs::path(TRANSFORMABLE_SOURCE_DIR) / "scenes";

struct Table1 {
    const char* scene;
    size_t bones, virtualBones, sourceVertices, targetVertices;
};
// Paper Table 1 (board-chair's chair: 44 vertices against the paper's 38, see tools/).
const Table1 kTable1[] = {
    {"board-chair", 6, 4, 8, 38}, {"cylinder-toy", 5, 2, 42, 246}, {"car-robot", 10, 3, 842, 2226}};

bool mirrorSymmetric(const TriangleMesh& m, double centreX) {
    std::set<std::tuple<long long, long long, long long>> verts;
    auto key = [](double x, double y, double z) {
        return std::make_tuple(std::llround(x * 1e5), std::llround(y * 1e5), std::llround(z * 1e5));
    };
    for (const auto& v : m.vertices) verts.insert(key(v.x - centreX, v.y, v.z));
    for (const auto& v : m.vertices)
        if (!verts.count(key(centreX - v.x, v.y, v.z))) return false;
    return true;
}

}  // namespace

TEST(Scenes, PaperScenesHaveTable1Sizes) {
    for (const Table1& t : kTable1) {
        SCOPED_TRACE(t.scene);
        const Scene scene = io::readScene((kScenes / t.scene / "scene.json").string());
        const io::SceneInputs in = io::loadSceneInputs(scene);
        EXPECT_EQ(in.target.realBoneCount(), t.bones);
        EXPECT_EQ(in.target.virtualBoneCount(), t.virtualBones);
        EXPECT_EQ(in.source.vertices.size(), t.sourceVertices);
        ASSERT_TRUE(in.hasTargetModel);
        const double tv = double(in.targetModel.vertices.size());
        EXPECT_NEAR(tv, double(t.targetVertices), 0.2 * double(t.targetVertices));
        for (const TriangleMesh* m : {&in.source, &in.targetModel}) {
            const MeshDiagnostics d = diagnose(*m);
            EXPECT_TRUE(d.closed);
            EXPECT_TRUE(d.consistentlyOriented);
            EXPECT_GT(d.signedVolume, 0.0);
            EXPECT_NEAR(d.bounds.centre().x, 0.0, 1e-9);
            EXPECT_TRUE(mirrorSymmetric(*m, 0.0));
        }
    }
}

TEST(Scenes, PaperScenesPrepare) {
    for (const Table1& t : kTable1) {
        SCOPED_TRACE(t.scene);
        const Scene scene = io::readScene((kScenes / t.scene / "scene.json").string());
        const io::SceneInputs in = io::loadSceneInputs(scene);
        const PrepareResult r = prepare(in.source, in.target, &in.targetModel);
        EXPECT_NEAR(r.scale, r.ds / r.dt, 1e-12);
        for (const auto& j : r.embedded.joints) EXPECT_TRUE(r.sourceBounds.contains(j.position)) << j.name;
        for (const auto& j : r.target.joints) {
            if (j.symmetry == Symmetry::Central) {
                EXPECT_NEAR(r.plane.signedDistance(j.position), 0.0, 1e-12);
            } else {
                EXPECT_LT(glm::length(r.plane.mirror(j.position) - r.target.joints[size_t(j.mirror)].position), 1e-12);
            }
        }
    }
}

TEST(Scenes, GeneratorReproducesCommittedFiles) {
    const fs::path out = testutil::tempDir("scenes");
    const testutil::Run r = testutil::run(std::string(TRANSFORMABLE_MAKE_SCENES) + " " + out.string());
    ASSERT_EQ(r.status, 0) << r.err;
    size_t compared = 0;
    for (const auto& e : fs::recursive_directory_iterator(out)) {
        if (!e.is_regular_file()) continue;
        const fs::path committed = kScenes / fs::relative(e.path(), out);
        ASSERT_TRUE(fs::exists(committed)) << committed;
        EXPECT_EQ(testutil::readFile(e.path()), testutil::readFile(committed)) << committed;
        ++compared;
    }
    EXPECT_GE(compared, 13u);
    fs::remove_all(out);
}

TEST(Scenes, TruckHumanoidFromRealAssets) {
    if (!fs::exists("/usr/share/assimp/models/BVH/01_01.bvh")) GTEST_SKIP() << "assimp-testmodels not installed";
    const Scene scene = io::readScene((kScenes / "truck-humanoid" / "scene.json").string());
    const io::SceneInputs in = io::loadSceneInputs(scene);
    EXPECT_EQ(in.targetFormat, "bvh");
    EXPECT_EQ(in.target.realBoneCount(), 10u);
    EXPECT_GT(in.importedRealBones, 20u);
    EXPECT_GT(in.source.triangles.size(), 1000u);
    PrepareOptions o;
    o.rotateDeg = scene.target.rotateDeg;
    o.planeNormalGiven = scene.planeNormalGiven;
    o.planeNormal = scene.planeNormal;
    const PrepareResult r = prepare(in.source, in.target, nullptr, o);
    // The truck is symmetric about Z = 0; the figure's arms end up spread along Z.
    EXPECT_NEAR(r.plane.normal.z, 1.0, 1e-12);
    const Joint& hand = r.target.joints[size_t(r.target.jointIndex("LFingers_end"))];
    EXPECT_GT(std::abs(r.plane.signedDistance(hand.position)), 0.2 * r.ds);
    for (const auto& j : r.embedded.joints) EXPECT_TRUE(r.sourceBounds.contains(j.position)) << j.name;
}
