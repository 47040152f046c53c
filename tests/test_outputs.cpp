// The outputs of `run` on the three paper scenes and the three real-asset scenes, as made by ctest's
// web_outputs fixture (web/run-scenes.sh): masks.exr read back with OpenEXR against an
// independent rasterization with the file's own camera, the Cryptomatte manifest against the
// part names, and the pictures. The web tests check the .glb files and the viewer.
#include "Rasterize.h"
#include "TestUtil.h"

#include "transformable/io/GltfIO.h"
#include "transformable/io/ImageIO.h"
#include "transformable/io/MeshIO.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <set>

namespace fs = std::filesystem;
namespace tf = transformable;
using nlohmann::json;

class Outputs : public ::testing::TestWithParam<const char*> {};

TEST_P(Outputs, MasksMatchAnIndependentRasterizationAndNameTheParts) {
    const fs::path dir = fs::path(TRANSFORMABLE_WEB_OUT) / GetParam();
    const json report = json::parse(testutil::readFile(dir / "report.json"));
    const tf::io::MasksExr m = tf::io::readMasksExr((dir / "masks.exr").string());
    const tf::io::GltfAnimation anim = tf::io::readGlbAnimation((dir / "transformation.glb").string());
    const size_t parts = anim.names.size();
    ASSERT_EQ(parts, report["parts"].size());
    std::vector<tf::TriangleMesh> meshes;
    for (const auto& n : anim.names) meshes.push_back(tf::io::readMesh((dir / "parts" / (n + ".obj")).string()).mesh);
    std::vector<tf::RenderItem> items(parts);
    for (size_t i = 0; i < parts; ++i) {
        items[i].mesh = &meshes[i];
        items[i].pose = anim.poses.back()[i];  // masks.exr shows the transformed pose
        items[i].id = uint32_t(i + 1);
    }
    const std::vector<uint32_t> theirs = testutil::rasterize(items, m.camera);
    std::vector<size_t> a(parts + 1, 0), b(parts + 1, 0);
    for (size_t p = 0; p < m.partId.size(); ++p) {
        ASSERT_LE(m.partId[p], parts) << "pixel " << p;  // a part or the background
        ++a[m.partId[p]];
        ++b[theirs[p]];
    }
    size_t compared = 0;
    for (size_t i = 1; i <= parts; ++i) {
        if (b[i] < 100) continue;  // a sliver: a few pixels say nothing about 1 %
        EXPECT_NEAR(double(a[i]), double(b[i]), 0.01 * double(b[i])) << anim.names[i - 1];
        ++compared;
    }
    EXPECT_GE(compared, parts / 2);
    std::string key;
    for (const auto& kv : m.strings)
        if (kv.first.rfind("cryptomatte/", 0) == 0 && kv.first.size() > 9 && kv.first.substr(kv.first.size() - 9) == "/manifest")
            key = kv.first;
    ASSERT_FALSE(key.empty());
    const json manifest = json::parse(m.strings.at(key));
    std::set<std::string> names;
    for (const auto& kv : manifest.items()) {
        names.insert(kv.key());
        EXPECT_EQ(kv.value(), tf::io::cryptomatteHex(kv.key()));
    }
    EXPECT_EQ(names, std::set<std::string>(anim.names.begin(), anim.names.end()));
    EXPECT_EQ(m.strings.at("transformable/seed"), std::to_string(report["options"]["seed"].get<long long>()));
    for (const char* png : {"preview.png", "frames.png"}) EXPECT_GT(tf::io::readPng((dir / png).string()).width, 300) << png;
}

INSTANTIATE_TEST_SUITE_P(Scenes, Outputs, ::testing::Values("board-chair", "cylinder-toy", "car-robot", "truck-humanoid", "jeep-humanoid", "wuson-boxer"),
                         [](const ::testing::TestParamInfo<const char*>& i) {
                             std::string n = i.param;
                             for (char& c : n)
                                 if (c == '-') c = '_';
                             return n;
                         });
