// The command line: exit codes, one-line errors, prepare's JSON.
#include "TestUtil.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

const std::string kCli = TRANSFORMABLE_CLI;
const fs::path kScenes = fs::path(TRANSFORMABLE_SOURCE_DIR) / "scenes";

size_t lines(const std::string& s) { return size_t(std::count(s.begin(), s.end(), '\n')); }

}  // namespace

TEST(Cli, VersionAndHelp) {
    const testutil::Run v = testutil::run(kCli + " --version");
    EXPECT_EQ(v.status, 0);
    EXPECT_EQ(v.out.rfind("transformable ", 0), 0u) << v.out;
    const testutil::Run h = testutil::run(kCli + " prepare --help");
    EXPECT_EQ(h.status, 0);
    EXPECT_NE(h.out.find("--json"), std::string::npos);
}

TEST(Cli, BadUsageExitsTwo) {
    for (const char* args : {"", " frobnicate", " prepare", " prepare a.json --no-such-flag"}) {
        const testutil::Run r = testutil::run(kCli + args);
        EXPECT_EQ(r.status, 2) << args;
        EXPECT_EQ(r.err.rfind("transformable: error: ", 0), 0u) << args << ": " << r.err;
        EXPECT_EQ(lines(r.err), 1u) << r.err;
    }
}

TEST(Cli, PrepareJsonHasTheDocumentedKeys) {
    const std::string scene = (kScenes / "car-robot" / "scene.json").string();
    const testutil::Run r = testutil::run(kCli + " prepare " + scene + " --json");
    ASSERT_EQ(r.status, 0) << r.err;
    const json j = json::parse(r.out);
    for (const char* key : {"target", "embedded", "scale", "ds", "dt", "source_bbox", "symmetry_plane"})
        EXPECT_TRUE(j.contains(key)) << key;
    EXPECT_NEAR(j["scale"].get<double>(), j["ds"].get<double>() / j["dt"].get<double>(), 1e-12);
    const auto lo = j["source_bbox"][0], hi = j["source_bbox"][1];
    for (const auto& joint : j["embedded"]["joints"])
        for (int k = 0; k < 3; ++k) {
            EXPECT_GE(joint["position"][k].get<double>(), lo[k].get<double>());
            EXPECT_LE(joint["position"][k].get<double>(), hi[k].get<double>());
        }
    EXPECT_EQ(j["target"]["bones"].size(), 13u);
    EXPECT_EQ(j["target"]["root"], "pelvis");
    // The readable summary names the diagnostics.
    const testutil::Run s = testutil::run(kCli + " prepare " + scene);
    EXPECT_EQ(s.status, 0);
    EXPECT_NE(s.out.find("boundary edges"), std::string::npos);
    EXPECT_NE(s.out.find("10 real, 3 virtual"), std::string::npos);
}

TEST(Cli, BadInputIsOneLineNamingTheFileAndExitsTwo) {
    const fs::path dir = testutil::tempDir("cli");
    testutil::writeFile(dir / "syntax.json", "{\"source\": \"a.obj\",\n\"target\": {\n}");
    testutil::writeFile(dir / "unknown.json", "{\"source\": \"a.obj\", \"target\": {\"skeleton\": \"s.json\"}, \"colour\": 1}");
    testutil::writeFile(dir / "nomesh.json", "{\"source\": \"missing.obj\", \"target\": {\"skeleton\": \"s.json\"}}");
    testutil::writeFile(dir / "badskel.json",
                        "{\"source\": \"" + (kScenes / "board-chair" / "board.obj").string() +
                            "\", \"target\": {\"skeleton\": \"cycle.json\"}}");
    testutil::writeFile(dir / "cycle.json", R"({"joints": [
        {"name": "a", "position": [0, 0, 0]}, {"name": "b", "position": [0, 1, 0]}, {"name": "c", "position": [0, 2, 0]}],
      "bones": [{"from": "a", "to": "b"}, {"from": "b", "to": "c"}, {"from": "c", "to": "a"}]})");
    const struct {
        const char* scene;
        std::string file;
        const char* what;
    } cases[] = {
        {"syntax.json", (dir / "syntax.json").string(), "line 3, column"},
        {"unknown.json", (dir / "unknown.json").string(), "colour: unknown key"},
        {"nomesh.json", (dir / "missing.obj").string(), "no such file"},
        {"badskel.json", (dir / "cycle.json").string(), "cycle"},
        {"absent.json", (dir / "absent.json").string(), "no such file"},
    };
    for (const auto& c : cases) {
        const testutil::Run r = testutil::run(kCli + " prepare " + (dir / c.scene).string());
        EXPECT_EQ(r.status, 2) << c.scene;
        EXPECT_EQ(lines(r.err), 1u) << r.err;
        EXPECT_EQ(r.err.rfind("transformable: error: " + c.file + ": ", 0), 0u) << r.err;
        EXPECT_NE(r.err.find(c.what), std::string::npos) << r.err;
        EXPECT_TRUE(r.out.empty()) << r.out;
    }
    fs::remove_all(dir);
}
