// The real-asset scenes (Debian's assimp-testmodels): a glTF truck, a MilkShape jeep and toy,
// into a CMU BVH figure, a rigged DirectX figure and a boxing BVH. Each runs end to end at a
// small resolution with the robust inside test, gives readable outputs and a collision-free
// animation that `check` confirms. Run by `ctest -L assets`.
#include "TestUtil.h"

#include "transformable/Pipeline.h"
#include "transformable/io/GltfIO.h"
#include "transformable/io/ImageIO.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sstream>
#include <vector>

namespace fs = std::filesystem;
namespace tf = transformable;
using nlohmann::json;

class Assets : public ::testing::TestWithParam<const char*> {};

// Each asset scene runs end to end at resolution 40: run exits 0 exactly when the check finds
// the animation collision-free, and `check` from the files alone agrees. (Since the check
// sees thin parts cross, docs/design.md decision 13, not every asset animates free:
// docs/results.md.)
TEST_P(Assets, RunEndToEndAndCheck) {
    const fs::path dir = testutil::tempDir(std::string("asset-") + GetParam());
    const std::string out = (dir / "out").string();
    const testutil::Run r = testutil::run(std::string(TRANSFORMABLE_CLI) + " run " +
                                          (fs::path(TRANSFORMABLE_SOURCE_DIR) / "scenes" / GetParam() / "scene.json").string() +
                                          " --out " + out + " --resolution 40 --quiet");
    ASSERT_TRUE(r.status == 0 || r.status == 1) << r.err;
    const json report = json::parse(testutil::readFile(fs::path(out) / "report.json"));
    const bool free = report["check"]["collision_free"].get<bool>();
    EXPECT_EQ(r.status, free ? 0 : 1);
    EXPECT_EQ(free, report["check"]["collisions"].get<size_t>() == 0);
    EXPECT_EQ(report["quality"]["components_per_part"].get<int>(), 1);
    EXPECT_FALSE(report["planning"].contains("paper_level2_seconds"));  // not a scene of the paper
    EXPECT_GE(report["parts"].size(), 5u);
    const testutil::Run c = testutil::run(std::string(TRANSFORMABLE_CLI) + " check " + out + " --quiet");
    EXPECT_EQ(c.status, r.status) << c.err;
    const tf::io::GltfAnimation anim = tf::io::readGlbAnimation((fs::path(out) / "transformation.glb").string());
    EXPECT_EQ(anim.names.size(), report["parts"].size());
    EXPECT_EQ(tf::io::readMasksExr((fs::path(out) / "masks.exr").string()).width, 640);
    fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Scenes, Assets, ::testing::Values("truck-humanoid", "jeep-humanoid", "wuson-boxer"),
                         [](const ::testing::TestParamInfo<const char*>& i) {
                             std::string n = i.param;
                             for (char& ch : n)
                                 if (ch == '-') ch = '_';
                             return n;
                         });

// Voxel fidelity on an asset no scene uses: the spider's thin legs (an open mesh of 46
// shells). At resolution 64 the grid breaks them into fragments; the run says so and names
// a resolution that keeps them, which then gives no warning and a solid in far fewer pieces.
namespace {

const std::string kSpider = "/usr/share/assimp/models/OBJ/spider.obj";

tf::Scene spiderScene(const std::string& resolution) {
    std::istringstream in("{\"source\": \"" + kSpider +
                          "\", \"target\": {\"skeleton\": \"/usr/share/assimp/models/BVH/Boxing_Toes.bvh\", "
                          "\"max_bones\": 10}, \"resolution\": " + resolution + "}");
    return tf::io::readScene(in, "spider.json", "/tmp");
}

// Face-connected pieces of the solid's inside voxels (those the parts are cut from).
size_t pieces(const tf::Solid& s) {
    const tf::VoxelLattice& l = s.lattice;
    const uint16_t half = (tf::kFullOccupancy + 1) / 2;
    std::vector<char> seen(l.count(), 0);
    size_t n = 0;
    for (size_t v = 0; v < l.count(); ++v) {
        if (s.occupancy[v] < half || seen[v]) continue;
        ++n;
        std::vector<size_t> stack{v};
        seen[v] = 1;
        while (!stack.empty()) {
            const auto c = l.ijk(stack.back());
            stack.pop_back();
            for (int a = 0; a < 3; ++a)
                for (int d = -1; d <= 1; d += 2) {
                    auto q = c;
                    q[size_t(a)] += d;
                    if (q[0] < 0 || q[1] < 0 || q[2] < 0 || q[0] >= l.nx || q[1] >= l.ny || q[2] >= l.nz) continue;
                    const size_t w = l.index(q[0], q[1], q[2]);
                    if (s.occupancy[w] >= half && !seen[w]) {
                        seen[w] = 1;
                        stack.push_back(w);
                    }
                }
        }
    }
    return n;
}

}  // namespace

TEST(Fidelity, ThinLeggedAssetWarnsAtACoarseResolutionAndNotAtTheOneItNames) {
    const tf::PreparedScene coarse = tf::prepareScene(spiderScene("64"));
    EXPECT_GT(coarse.sourceFidelity.thinLostFraction, tf::kThinLostThreshold);
    ASSERT_EQ(coarse.warnings.size(), 1u);
    EXPECT_NE(coarse.warnings[0].find(kSpider + ": "), std::string::npos) << coarse.warnings[0];
    EXPECT_NE(coarse.warnings[0].find("resolution 64 loses"), std::string::npos) << coarse.warnings[0];
    const long long keeps = coarse.search.resolution;
    ASSERT_GT(keeps, 64);
    EXPECT_NE(coarse.warnings[0].find("resolution " + std::to_string(keeps) + " keeps them"), std::string::npos);
    for (const auto& p : coarse.search.probes) EXPECT_EQ(p.keeps, p.resolution >= keeps) << p.resolution;

    const tf::PreparedScene fine = tf::prepareScene(spiderScene(std::to_string(keeps)));
    EXPECT_TRUE(fine.warnings.empty()) << fine.warnings[0];
    EXPECT_FALSE(fine.search.ran());
    EXPECT_LE(fine.sourceFidelity.thinLostFraction, tf::kThinLostThreshold);
    EXPECT_LT(fine.sourceFidelity.maxDistanceVoxels * fine.source.solid.lattice.h,
              coarse.sourceFidelity.maxDistanceVoxels * coarse.source.solid.lattice.h);
    // The legs come through whole: a handful of pieces, not dozens of fragments.
    EXPECT_LT(4 * pieces(fine.source.solid), pieces(coarse.source.solid));
}

TEST(Fidelity, ResolutionAutoKeepsTheThinLegs) {
    const tf::PreparedScene a = tf::prepareScene(spiderScene("\"auto\""));
    ASSERT_TRUE(a.search.ran());
    EXPECT_EQ(a.scene.resolution, a.search.resolution);
    EXPECT_GT(a.scene.resolution, 64);
    EXPECT_LE(a.sourceFidelity.thinLostFraction, tf::kThinLostThreshold);
    EXPECT_TRUE(a.warnings.empty());
    EXPECT_EQ(a.search.probes.front().resolution, 64);  // auto starts at 64
    for (const auto& p : a.search.probes) EXPECT_EQ(p.keeps, p.resolution >= a.scene.resolution) << p.resolution;

    // The CLI: a warning line at 64; with --resolution auto none, and the search in report.json.
    const fs::path dir = testutil::tempDir("spider-auto");
    testutil::writeFile(dir / "scene.json", "{\"source\": \"" + kSpider +
                                                 "\", \"target\": {\"skeleton\": "
                                                 "\"/usr/share/assimp/models/BVH/Boxing_Toes.bvh\", \"max_bones\": 10}, "
                                                 "\"resolution\": 64}");
    const std::string cli = std::string(TRANSFORMABLE_CLI) + " segment " + (dir / "scene.json").string() + " --iterations 20 --quiet";
    const testutil::Run coarse = testutil::run(cli + " --out " + (dir / "coarse").string());
    EXPECT_EQ(coarse.status, 0) << coarse.err;
    EXPECT_NE(coarse.err.find("transformable: warning: " + kSpider + ": "), std::string::npos) << coarse.err;
    const testutil::Run automatic = testutil::run(cli + " --resolution auto --out " + (dir / "auto").string());
    EXPECT_EQ(automatic.status, 0) << automatic.err;
    EXPECT_EQ(automatic.err.find("warning: " + kSpider), std::string::npos) << automatic.err;
    const json report = json::parse(testutil::readFile(dir / "auto" / "report.json"));
    EXPECT_EQ(report["scene"]["resolution"], "auto");
    EXPECT_EQ(report["inputs"]["resolution"].get<long long>(), a.scene.resolution);
    EXPECT_EQ(report["options"]["resolution"].get<long long>(), a.scene.resolution);
    EXPECT_TRUE(report["inputs"]["resolution_search"]["automatic"].get<bool>());
    EXPECT_LE(report["inputs"]["source"]["fidelity"]["thin_lost_fraction"].get<double>(), tf::kThinLostThreshold);
    const json coarseReport = json::parse(testutil::readFile(dir / "coarse" / "report.json"));
    EXPECT_GT(coarseReport["inputs"]["source"]["fidelity"]["thin_lost_fraction"].get<double>(), tf::kThinLostThreshold);
    EXPECT_FALSE(coarseReport["inputs"]["resolution_search"]["automatic"].get<bool>());
    fs::remove_all(dir);
}
