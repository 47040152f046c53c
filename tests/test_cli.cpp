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
    // Both meshes' fidelity at the scene's resolution; the car and the robot are kept whole.
    EXPECT_EQ(j["resolution"], 128);
    for (const char* m : {"source", "target"}) {
        const json& f = j["fidelity"][m];
        for (const char* key : {"max_distance_voxels", "mean_distance_voxels", "area_lost_fraction", "thin_features",
                                "thin_lost_fraction", "hidden_fraction", "samples"})
            EXPECT_TRUE(f.contains(key)) << m << " " << key;
        EXPECT_LE(f["thin_lost_fraction"].get<double>(), 0.01) << m;
    }
    EXPECT_FALSE(j.contains("resolution_search"));  // nothing lost: no search
    // The readable summary names the diagnostics.
    const testutil::Run s = testutil::run(kCli + " prepare " + scene);
    EXPECT_EQ(s.status, 0);
    EXPECT_NE(s.out.find("boundary edges"), std::string::npos);
    EXPECT_NE(s.out.find("10 real, 3 virtual"), std::string::npos);
    EXPECT_NE(s.out.find("source fidelity: "), std::string::npos);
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

TEST(Cli, MeasureTwoBoxesAsJson) {
    const fs::path dir = testutil::tempDir("measure");
    auto box = [](double x0, double y0, double z0, double x1, double y1, double z1) {
        std::string s;
        for (int i = 0; i < 8; ++i)
            s += "v " + std::to_string(i & 1 ? x1 : x0) + " " + std::to_string(i & 2 ? y1 : y0) + " " +
                 std::to_string(i & 4 ? z1 : z0) + "\n";
        return s + "f 1 3 2\nf 2 3 4\nf 5 6 7\nf 6 8 7\nf 1 2 5\nf 2 6 5\nf 3 7 4\nf 4 7 8\nf 1 5 3\nf 3 5 7\nf 2 4 6\nf 4 8 6\n";
    };
    testutil::writeFile(dir / "a.obj", box(0, 0, 0, 2, 1, 1));
    testutil::writeFile(dir / "b.obj", box(0, 0, 0, 1, 1, 1));
    // B moved by +1.5 along x: overlap [1.5, 2] x [0, 1] x [0, 1] = 0.5.
    const testutil::Run r = testutil::run(kCli + " measure " + (dir / "a.obj").string() + " " + (dir / "b.obj").string() +
                                          " --transform-b '1.5 0 0 1 0 0 0' --json");
    ASSERT_EQ(r.status, 0) << r.err;
    const json j = json::parse(r.out);
    EXPECT_NEAR(j["a"]["volume"].get<double>(), 2.0, 0.01);
    EXPECT_NEAR(j["b"]["volume"].get<double>(), 1.0, 0.005);
    EXPECT_NEAR(j["intersection"].get<double>(), 0.5, 0.0025);
    EXPECT_NEAR(j["difference"].get<double>(), 1.5, 0.0075);
    EXPECT_EQ(j["a"]["inside_test"], "winding");
    EXPECT_TRUE(j["a"]["closed"].get<bool>());
    for (const char* key : {"voxel_size", "active_voxels", "seconds"}) EXPECT_TRUE(j.contains(key)) << key;
    // Boxes whose faces lie on the lattice: kept whole, to within the rounded edges.
    for (const char* m : {"a", "b"}) {
        const json& f = j[m]["fidelity"];
        EXPECT_EQ(f["area_lost_fraction"].get<double>(), 0.0) << m;
        EXPECT_EQ(f["thin_lost_fraction"].get<double>(), 0.0) << m;
        EXPECT_LT(f["max_distance_voxels"].get<double>(), 1.0) << m;
        EXPECT_GT(f["samples"].get<size_t>(), 1000u) << m;
    }
    // The paper's bounding boxes: the same boxes, by hand.
    const testutil::Run b = testutil::run(kCli + " measure " + (dir / "a.obj").string() + " " + (dir / "b.obj").string() +
                                          " --transform-b '1.5 0 0 1 0 0 0' --volume bbox --json");
    ASSERT_EQ(b.status, 0) << b.err;
    EXPECT_NEAR(json::parse(b.out)["intersection"].get<double>(), 0.5, 1e-6);
    // Bad input: one line, exit 2.
    const testutil::Run bad = testutil::run(kCli + " measure " + (dir / "a.obj").string() + " --transform-b '1 2 3'");
    EXPECT_EQ(bad.status, 2);
    EXPECT_EQ(lines(bad.err), 1u);
    fs::remove_all(dir);
}
