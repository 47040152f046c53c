// The real-asset scenes (Debian's assimp-testmodels): a glTF truck, a MilkShape jeep and toy,
// into a CMU BVH figure, a rigged DirectX figure and a boxing BVH. Each runs end to end at a
// small resolution with the robust inside test, gives readable outputs and a collision-free
// animation that `check` confirms. Run by `ctest -L assets`.
#include "TestUtil.h"

#include "transformable/io/GltfIO.h"
#include "transformable/io/ImageIO.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace fs = std::filesystem;
namespace tf = transformable;
using nlohmann::json;

class Assets : public ::testing::TestWithParam<const char*> {};

TEST_P(Assets, RunEndToEndCollisionFree) {
    const fs::path dir = testutil::tempDir(std::string("asset-") + GetParam());
    const std::string out = (dir / "out").string();
    const testutil::Run r = testutil::run(std::string(TRANSFORMABLE_CLI) + " run " +
                                          (fs::path(TRANSFORMABLE_SOURCE_DIR) / "scenes" / GetParam() / "scene.json").string() +
                                          " --out " + out + " --resolution 40 --quiet");
    EXPECT_EQ(r.status, 0) << r.err;
    const json report = json::parse(testutil::readFile(fs::path(out) / "report.json"));
    EXPECT_TRUE(report["check"]["collision_free"].get<bool>());
    EXPECT_NEAR(report["quality"]["parts_volume_fraction"].get<double>(), 1.0, 0.01);
    EXPECT_GE(report["parts"].size(), 5u);
    const testutil::Run c = testutil::run(std::string(TRANSFORMABLE_CLI) + " check " + out + " --quiet");
    EXPECT_EQ(c.status, 0) << c.err;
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
