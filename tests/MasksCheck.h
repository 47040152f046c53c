// The part masks of a `run` folder, read back with OpenEXR: every partId is a part or the
// background, each part's pixel count matches an independent rasterization with the file's
// own camera within 1 %, the Cryptomatte manifest names the parts with their hashes, the
// provenance carries the seed, and the pictures are PNGs.
#pragma once

#include "Rasterize.h"
#include "TestUtil.h"

#include "transformable/io/GltfIO.h"
#include "transformable/io/ImageIO.h"
#include "transformable/io/MeshIO.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <set>

namespace testutil {

inline void expectMasksMatchTheParts(const std::filesystem::path& dir, const nlohmann::json& report) {
    namespace tf = transformable;
    using nlohmann::json;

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

}  // namespace testutil
