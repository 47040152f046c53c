// Bad input: one line "transformable: error: <file>: <what>", exit status 2, and no output
// folder (nor a partial one) left behind. Run by `ctest -L badinput`.
#include "TestUtil.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

const fs::path kScenes = fs::path(TRANSFORMABLE_SOURCE_DIR) / "scenes";

size_t lines(const std::string& s) { return size_t(std::count(s.begin(), s.end(), '\n')); }

// Runs `segment` on `scene` into dir/out and checks the bad-input contract.
void expectBadInput(const fs::path& dir, const std::string& scene, const std::string& file, const std::string& what,
                    const std::string& extra = "") {
    SCOPED_TRACE(scene + " (" + what + ")");
    const std::string out = (dir / "out").string();
    const testutil::Run r = testutil::run(std::string(TRANSFORMABLE_CLI) + " segment " + scene + " --out " + out +
                                          " --iterations 20 --resolution 24 --quiet " + extra);
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_EQ(lines(r.err), 1u) << r.err;
    EXPECT_EQ(r.err.rfind("transformable: error: " + file + ": ", 0), 0u) << r.err;
    EXPECT_NE(r.err.find(what), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out));
    for (const auto& e : fs::directory_iterator(dir))
        EXPECT_EQ(e.path().filename().string().find(".out.partial"), std::string::npos) << e.path();
}

// A scene in `dir` whose source is `source` and whose skeleton is `skeleton` (paths), with
// `extra` merged into the scene.
std::string writeScene(const fs::path& dir, const std::string& name, const std::string& source, const std::string& skeleton,
                       const json& extra = json::object()) {
    json scene = {{"source", source}, {"target", {{"skeleton", skeleton}}}};
    scene.merge_patch(extra);
    const fs::path p = dir / name;
    testutil::writeFile(p, scene.dump());
    return p.string();
}

const char* kCube = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nv 0 0 1\nv 1 0 1\nv 0 1 1\nv 1 1 1\n"
                    "f 1 3 2\nf 2 3 4\nf 5 6 7\nf 6 8 7\nf 1 2 5\nf 2 6 5\nf 3 7 4\nf 4 7 8\nf 1 5 3\nf 3 5 7\nf 2 4 6\nf 4 8 6\n";

json goodSkeleton() {
    return json::parse(R"({"joints": [
      {"name": "pelvis", "position": [0.5, 0.5, 0.5]}, {"name": "chest", "position": [0.5, 0.9, 0.5]},
      {"name": "hip.L", "position": [0.7, 0.4, 0.5]}, {"name": "hip.R", "position": [0.3, 0.4, 0.5]},
      {"name": "knee.L", "position": [0.7, 0.1, 0.5]}, {"name": "knee.R", "position": [0.3, 0.1, 0.5]}],
     "bones": [{"name": "spine", "from": "pelvis", "to": "chest"},
      {"name": "hips.L", "from": "pelvis", "to": "hip.L", "virtual": true},
      {"name": "hips.R", "from": "pelvis", "to": "hip.R", "virtual": true},
      {"name": "thigh.L", "from": "hip.L", "to": "knee.L"}, {"name": "thigh.R", "from": "hip.R", "to": "knee.R"}]})");
}

}  // namespace

TEST(BadInput, EveryInvalidFileOfAssimpTestModels) {
    const fs::path invalid = "/usr/share/assimp/models/invalid";
    if (!fs::exists(invalid)) GTEST_SKIP() << "assimp-testmodels not installed";
    const fs::path dir = testutil::tempDir("bad-assimp");
    testutil::writeFile(dir / "sk.json", goodSkeleton().dump());
    size_t n = 0;
    for (const auto& e : fs::directory_iterator(invalid)) {
        if (e.path().filename() == "readme.txt") continue;
        expectBadInput(dir, writeScene(dir, "scene.json", e.path().string(), (dir / "sk.json").string()), e.path().string(), "");
        ++n;
    }
    EXPECT_GE(n, 14u);
    fs::remove_all(dir);
}

TEST(BadInput, BrokenMeshFiles) {
    const fs::path dir = testutil::tempDir("bad-mesh");
    testutil::writeFile(dir / "sk.json", goodSkeleton().dump());
    const std::string sk = (dir / "sk.json").string();
    std::string noise;
    for (int i = 0; i < 4096; ++i) noise += char((i * 7919 + 13) % 251);
    const std::string cube = kCube;
    const struct {
        const char* name;
        std::string text;
        const char* what;
    } meshes[] = {
        {"empty.obj", "", "empty"},
        {"truncated.obj", cube.substr(0, 70), "cannot read mesh"},
        {"noise.stl", noise, "cannot read mesh"},
        {"noise.obj", noise, ""},
        {"noise.glb", noise, "cannot read mesh"},
        {"points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n", ""},
        {"plane.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n", "no volume"},
        {"nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 3 4\nf 1 4 2\nf 2 4 3\n", "NaN"},
        {"degenerate.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 3 0 0\nf 1 2 3\nf 2 3 4\n", ""},
    };
    for (const auto& m : meshes) {
        testutil::writeFile(dir / m.name, m.text);
        expectBadInput(dir, writeScene(dir, "scene.json", (dir / m.name).string(), sk), (dir / m.name).string(), m.what);
    }
    fs::create_directories(dir / "folder.obj");
    expectBadInput(dir, writeScene(dir, "scene.json", (dir / "folder.obj").string(), sk), (dir / "folder.obj").string(), "folder");
    expectBadInput(dir, writeScene(dir, "scene.json", (dir / "missing.obj").string(), sk), (dir / "missing.obj").string(),
                   "no such file");
    fs::remove_all(dir);
}

TEST(BadInput, ImpossibleSkeletons) {
    const fs::path dir = testutil::tempDir("bad-skeleton");
    testutil::writeFile(dir / "cube.obj", kCube);
    const std::string cube = (dir / "cube.obj").string();
    auto with = [&](const char* name, const std::function<void(json&)>& edit, const char* what) {
        json s = goodSkeleton();
        edit(s);
        testutil::writeFile(dir / name, s.dump());
        expectBadInput(dir, writeScene(dir, "scene.json", cube, (dir / name).string()), (dir / name).string(), what);
    };
    with("unknown.json", [](json& s) { s["bones"][0]["to"] = "neck"; }, "unknown joint 'neck'");
    with("cycle.json", [](json& s) { s["bones"].push_back({{"from", "chest"}, {"to", "knee.L"}}); }, "cycle");
    with("disconnected.json", [](json& s) { s["joints"].push_back({{"name", "tail"}, {"position", {0.5, 0.2, 0.9}}}); }, "not connected");
    with("zero.json", [](json& s) { s["joints"][1]["position"] = s["joints"][0]["position"]; }, "zero length");
    with("nomirror.json", [](json& s) {
        for (auto& j : s["joints"]) j["symmetry"] = "central";
        s["joints"][2]["symmetry"] = "left";
    }, "mirror");
    with("notright.json", [](json& s) {
        for (auto& j : s["joints"]) j["symmetry"] = "central";
        s["joints"][2]["symmetry"] = "left";
        s["joints"][2]["mirror"] = "knee.R";
    }, "mirror");
    with("duplicate.json", [](json& s) { s["joints"][1]["name"] = "pelvis"; }, "duplicate joint name");
    with("noreal.json", [](json& s) { for (auto& b : s["bones"]) b["virtual"] = true; }, "no real");
    // Bone names become part file names: nothing that leaves the parts folder.
    with("path.json", [](json& s) { s["bones"][0]["name"] = "../../escape"; }, "cannot be a file name");
    with("control.json", [](json& s) { s["bones"][0]["name"] = "spine\n"; }, "not printable UTF-8");
    // Found by the BVH fuzzer: a joint name that is not UTF-8 broke the JSON report.
    const fs::path bvh = fs::path(TRANSFORMABLE_SOURCE_DIR) / "tests/fuzz/regressions/bvh/invalid-utf8-joint-name.bvh";
    expectBadInput(dir, writeScene(dir, "scene.json", cube, bvh.string()), bvh.string(), "not printable UTF-8");
    fs::remove_all(dir);
}

TEST(BadInput, BadScenes) {
    const fs::path dir = testutil::tempDir("bad-scene");
    testutil::writeFile(dir / "cube.obj", kCube);
    testutil::writeFile(dir / "sk.json", goodSkeleton().dump());
    const std::string cube = (dir / "cube.obj").string(), sk = (dir / "sk.json").string();
    testutil::writeFile(dir / "syntax.json", "{\"source\": \"cube.obj\",\n \"target\": }");
    expectBadInput(dir, (dir / "syntax.json").string(), (dir / "syntax.json").string(), "line 2, column");
    testutil::writeFile(dir / "nan.json", "{\"source\": \"cube.obj\", \"target\": {\"skeleton\": \"sk.json\"},\n \"weights\": {\"w1\": NaN}}");
    expectBadInput(dir, (dir / "nan.json").string(), (dir / "nan.json").string(), "invalid JSON");
    const struct {
        const char* name;
        json extra;
        const char* what;
    } scenes[] = {
        {"unknown.json", {{"colour", "red"}}, "colour: unknown key"},
        {"type.json", {{"resolution", "high"}}, "resolution: must be a whole number or \"auto\""},
        {"negative.json", {{"resolution", -64}}, "resolution: must be between"},
        {"absurd.json", {{"resolution", 1000000}}, "resolution: must be between"},
        {"weight.json", {{"weights", {{"w2", -1}}}}, "weights.w2"},
    };
    for (const auto& s : scenes) {
        const std::string p = writeScene(dir, s.name, cube, sk, s.extra);
        expectBadInput(dir, p, p, s.what);
    }
    // An output folder that would overwrite an input.
    const std::string p = writeScene(dir, "scene.json", cube, sk);
    const testutil::Run r = testutil::run(std::string(TRANSFORMABLE_CLI) + " segment " + p + " --out " + dir.string() + " --quiet");
    EXPECT_EQ(r.status, 2);
    EXPECT_NE(r.err.find("would overwrite the input"), std::string::npos) << r.err;
    EXPECT_TRUE(fs::exists(cube));
    fs::remove_all(dir);
}

TEST(BadInput, OverTheMemoryBudget) {
    const fs::path dir = testutil::tempDir("bad-memory");
    testutil::writeFile(dir / "cube.obj", kCube);
    testutil::writeFile(dir / "sk.json", goodSkeleton().dump());
    const std::string p = writeScene(dir, "scene.json", (dir / "cube.obj").string(), (dir / "sk.json").string());
    // Estimated before anything is voxelized: refused at once, with a resolution that fits.
    const std::string out = (dir / "out").string();
    const testutil::Run r = testutil::run(std::string(TRANSFORMABLE_CLI) + " run " + p + " --out " + out +
                                          " --resolution 2000 --max-memory 4G --quiet");
    EXPECT_EQ(r.status, 2) << r.err;
    EXPECT_EQ(lines(r.err), 1u) << r.err;
    EXPECT_EQ(r.err.rfind("transformable: error: " + p + ": resolution 2000 needs about ", 0), 0u) << r.err;
    EXPECT_NE(r.err.find("over the memory budget of 4.0 GiB"), std::string::npos) << r.err;
    const size_t at = r.err.find("; resolution ");
    ASSERT_NE(at, std::string::npos) << r.err;
    const long long fits = std::stoll(r.err.substr(at + 13));
    EXPECT_GT(fits, 100);
    EXPECT_LT(fits, 2000);
    EXPECT_FALSE(fs::exists(out));
    // A budget that no resolution fits says so; a malformed budget is bad usage.
    expectBadInput(dir, p, p, "no resolution would fit", "--max-memory 1M");
    expectBadInput(dir, p, "--max-memory 12X", "expected a positive size", "--max-memory 12X");
    fs::remove_all(dir);
}

TEST(BadInput, NumbersTooLargeForADouble) {
    // Found by the scene JSON fuzzer: nlohmann's out_of_range escaped as a run-time failure.
    const fs::path dir = testutil::tempDir("bad-overflow");
    testutil::writeFile(dir / "big.json", "{\"source\": \"cube.obj\", \"target\": {\"skeleton\": \"sk.json\"}, \"resolution\": 7e308}");
    expectBadInput(dir, (dir / "big.json").string(), (dir / "big.json").string(), "invalid JSON: number overflow parsing '7e308'");
    fs::remove_all(dir);
}
