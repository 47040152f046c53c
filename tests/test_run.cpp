// `transformable run`: segment, plan, export transformation.glb, check.
#include "MasksCheck.h"
#include "Shapes.h"
#include "TestUtil.h"
#include "transformable/Collision.h"
#include "transformable/Error.h"
#include "transformable/PaperFigures.h"
#include "transformable/io/GltfIO.h"
#include "transformable/io/ImageIO.h"
#include "transformable/io/MeshIO.h"

#include <gtest/gtest.h>
#include <glm/gtc/quaternion.hpp>
#include <nlohmann/json.hpp>
#include <tiny_gltf.h>

#include <set>

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// masks.exr of the transformed pose, read back with OpenEXR: ids are parts or background,
// each part's pixel count matches an independent rasterization with the file's own camera,
// and the Cryptomatte manifest names the parts. The pictures exist and are PNGs.
void checkMasksAndPictures(const std::string& out, const json& report) {
    namespace tf = transformable;
    std::set<std::string> files;
    for (const auto& f : report["files"]) files.insert(f.get<std::string>());
    for (const char* f : {"masks.exr", "preview.png", "frames.png"}) EXPECT_TRUE(files.count(f)) << f;
    testutil::expectMasksMatchTheParts(out, report);
    const tf::io::GltfAnimation anim = tf::io::readGlbAnimation((fs::path(out) / "transformation.glb").string());
    // The render verb: another view, another size, and a PNG beside it.
    const std::string exr = (fs::path(out) / "mid.exr").string(), pngPath = (fs::path(out) / "mid.png").string();
    const double mid = 0.5 * anim.times.back();
    const testutil::Run r = testutil::run(std::string(TRANSFORMABLE_CLI) + " render " + out + " --view time=" +
                                          std::to_string(mid) + " --width 96 --height 64 --spp 4 --quiet --out " + exr +
                                          " --png " + pngPath);
    ASSERT_EQ(r.status, 0) << r.err;
    EXPECT_EQ(tf::io::readMasksExr(exr).width, 96);
    EXPECT_EQ(tf::io::readPng(pngPath).height, 64);
    const testutil::Run bad = testutil::run(std::string(TRANSFORMABLE_CLI) + " render " + out + " --view sideways --quiet");
    EXPECT_EQ(bad.status, 2);
    EXPECT_NE(bad.err.find("--view sideways"), std::string::npos) << bad.err;
}

}  // namespace

// Provenance at build time: cmake/GitCommit.cmake, which the build runs every time
// (transformable_git_commit), writes the commit of the tree it is given. In a repository made
// here: a new commit is picked up at the next build, a tracked file changed marks the tree
// dirty, and a build with nothing changed leaves the file untouched (nothing recompiles).
TEST(Run, GitCommitIsTheBuildsCommitAndMarksADirtyTree) {
    const fs::path dir = testutil::tempDir("gitcommit");
    const std::string repo = (dir / "repo").string(), out = (dir / "GitCommit.cpp").string();
    const std::string git = "git -C " + repo + " -c user.name=test -c user.email=test@example.org ";
    fs::create_directories(repo);
    if (testutil::run("git init -q " + repo).status != 0) GTEST_SKIP() << "no git";
    auto commit = [&](const std::string& text) {
        testutil::writeFile(fs::path(repo) / "file.txt", text);
        ASSERT_EQ(testutil::run(git + "add file.txt").status, 0);
        ASSERT_EQ(testutil::run(git + "commit -q -m " + std::to_string(text.size())).status, 0);
    };
    auto build = [&] {
        return testutil::run(std::string(TRANSFORMABLE_CMAKE) + " -DSRC=" + repo + " -DOUT=" + out + " -P " +
                             (fs::path(TRANSFORMABLE_SOURCE_DIR) / "cmake/GitCommit.cmake").string());
    };
    auto head = [&] {
        const std::string h = testutil::run(git + "rev-parse --short HEAD").out;
        return h.substr(0, h.find_first_of(" \n"));
    };
    auto written = [&] {
        const std::string text = testutil::readFile(out);
        const size_t a = text.find("return \"") + 8;
        return text.substr(a, text.find('"', a) - a);
    };
    commit("one");
    ASSERT_EQ(build().status, 0);
    EXPECT_EQ(written(), head());
    const auto stamp = fs::last_write_time(out);
    ASSERT_EQ(build().status, 0);
    EXPECT_EQ(fs::last_write_time(out), stamp) << "rewritten with nothing changed";
    const std::string first = head();
    commit("two two");
    ASSERT_EQ(build().status, 0);
    EXPECT_NE(head(), first);
    EXPECT_EQ(written(), head()) << "a new commit after an incremental build";
    testutil::writeFile(fs::path(repo) / "file.txt", "changed");
    ASSERT_EQ(build().status, 0);
    EXPECT_EQ(written(), head() + "-dirty");
    fs::remove_all(dir);
}

TEST(Run, WritesTheAnimatedGlbAndThePlanningAndCheckFigures) {
    const fs::path dir = testutil::tempDir("run");
    const std::string out = (dir / "out").string();
    const testutil::Run r = testutil::run(std::string(TRANSFORMABLE_CLI) + " run " +
                                          (fs::path(TRANSFORMABLE_SOURCE_DIR) / "scenes/car-robot/scene.json").string() +
                                          " --out " + out + " --resolution 40 --iterations 600 --quiet");
    ASSERT_TRUE(r.status == 0 || r.status == 1) << r.err;  // 1: written, but the check found collisions
    const json report = json::parse(testutil::readFile(fs::path(out) / "report.json"));
    // Provenance: the commit the build was made from, read at build time.
    const testutil::Run head = testutil::run("git -C " + std::string(TRANSFORMABLE_SOURCE_DIR) + " rev-parse --short HEAD");
    if (head.status == 0 && !head.out.empty()) {
        const std::string commit = head.out.substr(0, head.out.find_first_of(" \n"));
        EXPECT_EQ(report["transformable"]["git_commit"].get<std::string>().rfind(commit, 0), 0u)
            << report["transformable"]["git_commit"] << " vs " << commit;
    }
    const json& p = report["planning"];
    const size_t groups = p["groups"].get<size_t>();
    EXPECT_EQ(p["tree_nodes"].get<size_t>(), size_t(1) << groups);
    EXPECT_EQ(p["tree_edges"].get<size_t>(), groups << (groups - 1));
    EXPECT_EQ(p["order"].size(), groups);
    EXPECT_GE(p["segments"].size(), groups);  // a split group moves its parts one by one
    for (const char* k : {"level1_seconds", "level2_seconds"}) EXPECT_TRUE(p.contains(k)) << k;
    double last = 0.0;
    for (const auto& s : p["segments"]) {
        EXPECT_NEAR(s["start"].get<double>(), last, 1e-9);
        EXPECT_GT(s["end"].get<double>(), s["start"].get<double>());
        last = s["end"].get<double>();
        const std::string status = s["status"];
        EXPECT_TRUE(status == "solved" || status == "approximate" || status == "failed") << status;
    }
    const json& c = report["check"];
    for (const char* k : {"collision_free", "in_path_collisions", "frames_checked"}) EXPECT_TRUE(c.contains(k)) << k;
    EXPECT_EQ(c["collision_free"].get<bool>(), r.status == 0);
    EXPECT_GE(c["frames_checked"].get<size_t>(), 4 * (report["planning"]["keyframes"].get<size_t>() - 1));

    // The glTF: one node per part with one single-primitive mesh, and the clip "transform".
    tinygltf::Model m;
    tinygltf::TinyGLTF loader;
    std::string err, warn;
    ASSERT_TRUE(loader.LoadBinaryFromFile(&m, &err, &warn, (fs::path(out) / "transformation.glb").string())) << err;
    const size_t parts = report["parts"].size();
    ASSERT_EQ(m.nodes.size(), parts);
    for (size_t i = 0; i < parts; ++i) {
        EXPECT_EQ(m.nodes[i].name, report["parts"][i]["bone"].get<std::string>());
        ASSERT_GE(m.nodes[i].mesh, 0);
        EXPECT_EQ(m.meshes[size_t(m.nodes[i].mesh)].primitives.size(), 1u);
    }
    ASSERT_EQ(m.animations.size(), 1u);
    EXPECT_EQ(m.animations[0].name, "transform");
    EXPECT_EQ(m.animations[0].channels.size(), 2 * parts);
    for (const auto& s : m.animations[0].samplers) {
        const tinygltf::Accessor& in = m.accessors[size_t(s.input)];
        EXPECT_EQ(in.minValues.size(), 1u);
        EXPECT_EQ(in.maxValues.size(), 1u);
        EXPECT_NEAR(in.maxValues[0], last, 1e-4);
        EXPECT_EQ(s.interpolation, "LINEAR");
    }
    // Rotation keys are unit quaternions, kept in one hemisphere from key to key.
    for (const auto& ch : m.animations[0].channels) {
        if (ch.target_path != "rotation") continue;
        const tinygltf::Accessor& a = m.accessors[size_t(m.animations[0].samplers[size_t(ch.sampler)].output)];
        const tinygltf::BufferView& v = m.bufferViews[size_t(a.bufferView)];
        const float* q = reinterpret_cast<const float*>(m.buffers[size_t(v.buffer)].data.data() + v.byteOffset + a.byteOffset);
        for (size_t k = 0; k < a.count; ++k) {
            const double n = std::sqrt(q[4 * k] * q[4 * k] + q[4 * k + 1] * q[4 * k + 1] + q[4 * k + 2] * q[4 * k + 2] + q[4 * k + 3] * q[4 * k + 3]);
            EXPECT_NEAR(n, 1.0, 1e-5);
            if (k > 0) {
                const double d = q[4 * k] * q[4 * k - 4] + q[4 * k + 1] * q[4 * k - 3] + q[4 * k + 2] * q[4 * k - 2] + q[4 * k + 3] * q[4 * k - 1];
                EXPECT_GE(d, 0.0);
            }
        }
        // At t = 0 the parts rest: identity rotation.
        EXPECT_NEAR(q[3], 1.0, 1e-6);
    }
    // The static models: source.glb (parts in place) and transformed.glb (the end pose).
    auto load = [](const fs::path& f) {
        tinygltf::Model model;
        tinygltf::TinyGLTF l;
        std::string e, w;
        const std::string bytes = testutil::readFile(f);
        EXPECT_TRUE(l.LoadBinaryFromMemory(&model, &e, &w, reinterpret_cast<const unsigned char*>(bytes.data()), unsigned(bytes.size()))) << e;
        return model;
    };
    auto firstVertex = [](const tinygltf::Model& model, size_t node) {
        const tinygltf::Node& n = model.nodes[node];
        const tinygltf::Accessor& a = model.accessors[size_t(model.meshes[size_t(n.mesh)].primitives[0].attributes.at("POSITION"))];
        const tinygltf::BufferView& v = model.bufferViews[size_t(a.bufferView)];
        const float* p = reinterpret_cast<const float*>(model.buffers[0].data.data() + v.byteOffset + a.byteOffset);
        return glm::dvec3(p[0] + n.translation[0], p[1] + n.translation[1], p[2] + n.translation[2]);
    };
    const tinygltf::Model src = load(fs::path(out) / "source.glb"), dst = load(fs::path(out) / "transformed.glb");
    EXPECT_TRUE(src.animations.empty());
    EXPECT_TRUE(dst.animations.empty());
    ASSERT_EQ(src.nodes.size(), parts);
    ASSERT_EQ(dst.nodes.size(), parts);
    // The end of the clip carries each source vertex onto the transformed model's vertex.
    const size_t lastKey = m.accessors[size_t(m.animations[0].samplers[0].input)].count - 1;
    for (size_t i = 0; i < parts; ++i) {
        const glm::dvec3 rest = firstVertex(src, i), moved = firstVertex(dst, i);
        glm::dvec3 t(0.0);
        glm::dquat q(1, 0, 0, 0);
        for (const auto& ch : m.animations[0].channels) {
            if (ch.target_node != int(i)) continue;
            const tinygltf::Accessor& a = m.accessors[size_t(m.animations[0].samplers[size_t(ch.sampler)].output)];
            const tinygltf::BufferView& v = m.bufferViews[size_t(a.bufferView)];
            const float* f = reinterpret_cast<const float*>(m.buffers[0].data.data() + v.byteOffset + a.byteOffset);
            if (ch.target_path == "translation") t = glm::dvec3(f[3 * lastKey], f[3 * lastKey + 1], f[3 * lastKey + 2]);
            if (ch.target_path == "rotation") q = glm::dquat(f[4 * lastKey + 3], f[4 * lastKey], f[4 * lastKey + 1], f[4 * lastKey + 2]);
        }
        const glm::dvec3 pivot(m.nodes[i].translation[0], m.nodes[i].translation[1], m.nodes[i].translation[2]);
        const glm::dvec3 animated = glm::mat3_cast(glm::normalize(q)) * (rest - pivot) + t;
        EXPECT_LT(glm::length(animated - moved), 1e-4) << m.nodes[i].name;
    }
    // `check` re-examines the folder from its files and agrees on whether it is collision-free.
    const testutil::Run again = testutil::run(std::string(TRANSFORMABLE_CLI) + " check " + out + " --quiet");
    EXPECT_EQ(again.status, r.status) << again.err;
    checkMasksAndPictures(out, report);
    fs::remove_all(dir);
}

namespace {

// A hand-made run folder: two cubes a little apart; part 1 slides by `dx` and back.
fs::path handMadeRun(double dx) {
    using namespace transformable;
    const fs::path dir = testutil::tempDir("check");
    fs::create_directories(dir / "parts");
    std::vector<io::GltfPart> parts(2);
    parts[0].name = "left";
    parts[0].mesh = shapes::box(Vec3(0.0), Vec3(1.0));
    parts[1].name = "right";
    parts[1].mesh = shapes::box(Vec3(1.05, 0, 0), Vec3(2.05, 1, 1));
    parts[1].pivot = Vec3(1.05, 0.5, 0.5);
    for (const auto& p : parts) io::writeObj((dir / "parts" / (p.name + ".obj")).string(), p.mesh);
    std::vector<double> times = {0.0, 0.5, 1.0};
    std::vector<std::vector<RigidTransform>> poses(3, std::vector<RigidTransform>(2));
    poses[1][1].translation = Vec3(dx, 0, 0);
    io::writeGlb((dir / "transformation.glb").string(), parts, times, poses, json::object());
    const json report = {{"inputs", {{"voxel_size", 0.02}}},
                         {"planning", {{"segments", json::array({{{"start", 0.0}, {"end", 1.0}}})}}}};
    testutil::writeFile(dir / "report.json", report.dump());
    return dir;
}

}  // namespace

TEST(Check, ReadsTheFilesAndFindsInPathCollisions) {
    const std::string cli = TRANSFORMABLE_CLI;
    const fs::path apart = handMadeRun(0.5);  // away from the other cube: free
    EXPECT_EQ(testutil::run(cli + " check " + apart.string() + " --quiet").status, 0);
    const json a = json::parse(testutil::readFile(apart / "report.json"));
    EXPECT_TRUE(a["check"]["collision_free"].get<bool>());
    EXPECT_GE(a["check"]["frames_checked"].get<size_t>(), 8u);
    const fs::path into = handMadeRun(-0.4);  // 0.35 deep into the left cube half way
    EXPECT_EQ(testutil::run(cli + " check " + into.string() + " --quiet").status, 1);
    const json b = json::parse(testutil::readFile(into / "report.json"));
    EXPECT_FALSE(b["check"]["collision_free"].get<bool>());
    EXPECT_GT(b["check"]["in_path_collisions"].get<size_t>(), 0u);
    // Not a run folder: bad input.
    const testutil::Run bad = testutil::run(cli + " check " + (apart / "parts").string());
    EXPECT_EQ(bad.status, 2);
    EXPECT_EQ(bad.err.rfind("transformable: error: ", 0), 0u);
    fs::remove_all(apart);
    fs::remove_all(into);
}

TEST(Run, SameSeedSameReportAcrossRunsAndThreadCounts) {
    const fs::path dir = testutil::tempDir("determinism");
    auto report = [&](const std::string& name, int threads, const std::string& scene = "cylinder-toy",
                      const std::string& options = "--resolution 32 --iterations 300") {
        const std::string out = (dir / name).string();
        const testutil::Run r = testutil::run(std::string(TRANSFORMABLE_CLI) + " run " +
                                              (fs::path(TRANSFORMABLE_SOURCE_DIR) / "scenes" / scene / "scene.json").string() +
                                              " --out " + out + " " + options + " --quiet --threads " + std::to_string(threads));
        EXPECT_TRUE(r.status == 0 || r.status == 1) << r.err;
        json j = json::parse(testutil::readFile(fs::path(out) / "report.json"));
        // Everything but the clocks and the command line.
        std::function<void(json&)> strip = [&](json& v) {
            if (v.is_object()) {
                for (auto it = v.begin(); it != v.end();) {
                    const std::string& k = it.key();
                    if (k.find("seconds") != std::string::npos || k == "timings" || k == "command") it = v.erase(it);
                    else {
                        strip(*it);
                        ++it;
                    }
                }
            } else if (v.is_array()) {
                for (auto& e : v) strip(e);
            }
        };
        strip(j);
        j["options"].erase("threads");
        return j.dump(1);
    };
    const std::string a = report("a", 2), b = report("b", 2), c = report("c", 1);
    EXPECT_EQ(a, b);
    EXPECT_EQ(a, c);
    EXPECT_EQ(testutil::readFile(dir / "a" / "energy.csv"), testutil::readFile(dir / "c" / "energy.csv"));
    // The board-chair's front legs fail as a pair, are planned again and then split: the
    // searches that spend their whole expansion budget plan alike on 1 and 2 threads too.
    const std::string chair2 = report("chair2", 2, "board-chair", "--resolution 64 --refine none");
    EXPECT_NE(chair2.find("hip_front.L+hip_front.R:leg_front.L"), std::string::npos) << "no split to exercise";
    EXPECT_EQ(chair2, report("chair1", 1, "board-chair", "--resolution 64 --refine none"));
    fs::remove_all(dir);
}

TEST(Run, InterruptStopsCleanly) {
    const fs::path dir = testutil::tempDir("interrupt");
    const std::string out = (dir / "out").string();
    // Full resolution and many iterations: still annealing when the signal comes.
    const std::string cmd = std::string(TRANSFORMABLE_CLI) + " run " +
                            (fs::path(TRANSFORMABLE_SOURCE_DIR) / "scenes/car-robot/scene.json").string() + " --out " + out +
                            " --iterations 1000000 --quiet";
    const testutil::Run r = testutil::run("(" + cmd + " & pid=$!; sleep 1.5; kill -INT $pid; wait $pid; echo status=$?)");
    EXPECT_NE(r.out.find("status=130"), std::string::npos) << r.out << r.err;
    EXPECT_FALSE(fs::exists(out));
    size_t entries = 0;
    for (const auto& e : fs::directory_iterator(dir)) {
        (void)e;
        ++entries;
    }
    EXPECT_EQ(entries, 0u);  // no partial folder either
    fs::remove_all(dir);
}

TEST(Run, TimeLimitCoversTheWholeRunAndTheReportSaysWhatItReached) {
    const fs::path dir = testutil::tempDir("time-limit");
    const std::string out = (dir / "out").string();
    const testutil::Run r = testutil::run(std::string(TRANSFORMABLE_CLI) + " run " +
                                          (fs::path(TRANSFORMABLE_SOURCE_DIR) / "scenes/car-robot/scene.json").string() +
                                          " --out " + out + " --resolution 32 --iterations 100000000 --time-limit 0.5 --quiet");
    ASSERT_TRUE(r.status == 0 || r.status == 1) << r.err;
    const json report = json::parse(testutil::readFile(fs::path(out) / "report.json"));
    EXPECT_EQ(report["segmentation"]["status"], "time_limit");
    EXPECT_LT(report["segmentation"]["iterations"].get<long long>(), 100000000);
    EXPECT_TRUE(report["planning"]["time_limit_reached"].get<bool>());
    size_t timeouts = 0;
    for (const auto& s : report["planning"]["segments"]) timeouts += s["status"] == "timeout";
    EXPECT_GT(timeouts, 0u);
    // The outputs are complete all the same.
    for (const char* f : {"transformation.glb", "masks.exr", "preview.png", "frames.png"}) EXPECT_TRUE(fs::exists(fs::path(out) / f)) << f;
    fs::remove_all(dir);
}

TEST(Run, ZUpSourcesAreWrittenYUpAndReadBack) {
    namespace tf = transformable;
    const fs::path dir = testutil::tempDir("up");
    const fs::path scenes = fs::path(TRANSFORMABLE_SOURCE_DIR) / "scenes" / "cylinder-toy";
    json scene = json::parse(testutil::readFile(scenes / "scene.json"));
    scene["source"] = (scenes / scene["source"].get<std::string>()).string();
    scene["target"]["skeleton"] = (scenes / scene["target"]["skeleton"].get<std::string>()).string();
    if (scene["target"].contains("model")) scene["target"]["model"] = (scenes / scene["target"]["model"].get<std::string>()).string();
    testutil::writeFile(dir / "y.json", scene.dump());
    scene["up"] = "z";
    testutil::writeFile(dir / "z.json", scene.dump());
    for (const char* s : {"y", "z"}) {
        const testutil::Run r = testutil::run(std::string(TRANSFORMABLE_CLI) + " run " + (dir / (std::string(s) + ".json")).string() +
                                              " --out " + (dir / s).string() + " --resolution 28 --iterations 200 --refine none --quiet");
        ASSERT_TRUE(r.status == 0 || r.status == 1) << r.err;
    }
    // The same design: read back, the two files give the same source coordinates.
    const tf::io::GltfAnimation y = tf::io::readGlbAnimation((dir / "y" / "transformation.glb").string());
    const tf::io::GltfAnimation z = tf::io::readGlbAnimation((dir / "z" / "transformation.glb").string());
    ASSERT_EQ(y.names, z.names);
    ASSERT_EQ(y.times.size(), z.times.size());
    for (size_t i = 0; i < y.names.size(); ++i) {
        EXPECT_LT(glm::length(y.pivots[i] - z.pivots[i]), 1e-5);
        const tf::Vec3 p(0.1, 0.2, 0.3);
        EXPECT_LT(glm::length(y.poses.back()[i].apply(p) - z.poses.back()[i].apply(p)), 1e-4);
    }
    // In the file, the Z-up one is turned: (x, y, z) -> (x, z, -y).
    const json ry = json::parse(testutil::readFile(dir / "y" / "report.json"));
    const json rz = json::parse(testutil::readFile(dir / "z" / "report.json"));
    for (auto& kv : ry["poses"]["transformed"].items()) {
        const auto a = kv.value()["translation"], b = rz["poses"]["transformed"][kv.key()]["translation"];
        EXPECT_NEAR(b[0].get<double>(), a[0].get<double>(), 1e-9);
        EXPECT_NEAR(b[1].get<double>(), a[2].get<double>(), 1e-9);
        EXPECT_NEAR(b[2].get<double>(), -a[1].get<double>(), 1e-9);
    }
    EXPECT_EQ(ry["check"]["collision_free"], rz["check"]["collision_free"]);
    // `check` reads the turned file back into source coordinates and agrees with `run`.
    const testutil::Run c = testutil::run(std::string(TRANSFORMABLE_CLI) + " check " + (dir / "z").string() + " --quiet");
    EXPECT_EQ(c.status, rz["check"]["collision_free"].get<bool>() ? 0 : 1) << c.err;
    fs::remove_all(dir);
}

// The three paper scenes, with the defaults (placed parts) at resolution 64: run exits 0
// exactly when the check finds the animation collision-free (every sampled frame and both
// ends of every move included, a pair that a move let off too), and `check` from the files
// alone finds what `run` found. (Since the check sees thin parts cross, docs/design.md decision
// 13, these designs are not all collision-free: docs/results.md. The first design alone is
// planned, `--redesigns 0`: the redesigns are not what this compares, and they cost the most.)
TEST(Run, PaperScenesAreCheckedFromTheFilesAsRunCheckedThem) {
    namespace tf = transformable;
    const fs::path dir = testutil::tempDir("paper-scenes");
    for (const char* name : {"board-chair", "cylinder-toy", "car-robot"}) {
        SCOPED_TRACE(name);
        const std::string out = (dir / name).string();
        const testutil::Run r = testutil::run(std::string(TRANSFORMABLE_CLI) + " run " +
                                              (fs::path(TRANSFORMABLE_SOURCE_DIR) / "scenes" / name / "scene.json").string() +
                                              " --out " + out + " --resolution 64 --redesigns 0 --quiet");
        ASSERT_TRUE(r.status == 0 || r.status == 1) << r.err;
        const json report = json::parse(testutil::readFile(fs::path(out) / "report.json"));
        const bool free = report["check"]["collision_free"].get<bool>();
        EXPECT_EQ(r.status, free ? 0 : 1);
        EXPECT_EQ(report["check"]["collisions"].get<size_t>(),
                  report["check"]["in_path_collisions"].get<size_t>() + report["check"]["end_collisions"].get<size_t>());
        EXPECT_EQ(free, report["check"]["collisions"].get<size_t>() == 0);
        if (!report["check"]["end_pose_collision_free"].get<bool>()) {
            EXPECT_FALSE(free) << "a transformed pose that collides is a colliding frame";
        }
        // `check`, from the files alone, finds exactly what `run` found: the same part meshes
        // voxelized again on the same lattice, the same poses from transformation.glb.
        const testutil::Run c = testutil::run(std::string(TRANSFORMABLE_CLI) + " check " + out + " --quiet");
        EXPECT_EQ(c.status, r.status) << c.err;
        const json checked = json::parse(testutil::readFile(fs::path(out) / "report.json"));
        EXPECT_EQ(checked["check"]["frames_checked"], report["check"]["frames_checked"]);
        EXPECT_EQ(checked["check"]["collisions"], report["check"]["collisions"]);
        EXPECT_EQ(checked["check"]["end_pose_overlap_fraction"], report["check"]["end_pose_overlap_fraction"]);
        EXPECT_EQ(checked["check"]["end_pose_inseparable_pairs"], report["check"]["end_pose_inseparable_pairs"]);
        // The paper's own Table 1 figures for this scene, not the car's.
        EXPECT_EQ(report["planning"]["paper_level2_seconds"].get<double>(), tf::paperTable1(name)->level2Seconds);
        EXPECT_EQ(report["segmentation"]["paper_seconds_per_iteration"].get<double>(), tf::paperTable1(name)->secondsPerIteration);
        // A pair that a move had to let off (it collides where the move starts or ends) is a
        // collision to the check, which excuses nothing.
        for (const auto& s : report["planning"]["segments"])
            if (!s["allowed_contacts"].empty()) {
                EXPECT_FALSE(free) << s["group"];
            }
    }
    fs::remove_all(dir);
}

// A refined design with hollow parts: `check`, from the files alone, measures the end pose
// as `run` did (the hollows stay hollow when the part meshes are voxelized again), and the
// design's figures hold: surface kept, every part one piece, target.glb written.
TEST(Run, HollowRefinedDesignIsCheckedAsRunMeasuredIt) {
    const fs::path dir = testutil::tempDir("hollow");
    const std::string out = (dir / "out").string();
    const testutil::Run r = testutil::run(std::string(TRANSFORMABLE_CLI) + " run " +
                                          (fs::path(TRANSFORMABLE_SOURCE_DIR) / "scenes/cylinder-toy/scene.json").string() +
                                          " --out " + out + " --resolution 48 --iterations 150 --refine icm --hollow 2 --quiet");
    ASSERT_TRUE(r.status == 0 || r.status == 1) << r.err;
    const json run = json::parse(testutil::readFile(fs::path(out) / "report.json"));
    ASSERT_GT(run["refinement"]["left_out_voxels"].get<long long>(), 0);
    EXPECT_EQ(run["quality"]["source_surface_kept"].get<double>(), 1.0);
    EXPECT_EQ(run["quality"]["components_per_part"].get<int>(), 1);
    EXPECT_TRUE(fs::exists(fs::path(out) / "target.glb"));
    const testutil::Run c = testutil::run(std::string(TRANSFORMABLE_CLI) + " check " + out + " --quiet");
    EXPECT_EQ(c.status, r.status) << c.err;  // check agrees with run
    const json checked = json::parse(testutil::readFile(fs::path(out) / "report.json"));
    EXPECT_EQ(checked["check"]["collision_free"], run["check"]["collision_free"]);
    EXPECT_NEAR(checked["check"]["end_pose_overlap_fraction"].get<double>(),
                run["check"]["end_pose_overlap_fraction"].get<double>(), 0.02);
    EXPECT_NEAR(checked["check"]["end_pose_overlap_fraction"].get<double>(),
                run["quality"]["end_pose_overlap_fraction"].get<double>(), 0.02);
    fs::remove_all(dir);
}

// --restarts keeps the best-scoring of its seeds and says so; its design is that seed's.
TEST(Run, RestartsKeepTheBestSeed) {
    const fs::path dir = testutil::tempDir("restarts");
    const std::string out = (dir / "out").string();
    const testutil::Run r = testutil::run(std::string(TRANSFORMABLE_CLI) + " segment " +
                                          (fs::path(TRANSFORMABLE_SOURCE_DIR) / "scenes/board-chair/scene.json").string() +
                                          " --out " + out + " --resolution 32 --iterations 60 --refine fit --restarts 3 --seed 5 --quiet");
    ASSERT_EQ(r.status, 0) << r.err;
    const json report = json::parse(testutil::readFile(fs::path(out) / "report.json"));
    const json& rs = report["restarts"];
    ASSERT_EQ(rs["count"].get<int>(), 3);
    ASSERT_EQ(rs["scores"].size(), 3u);
    double best = -1e9;
    uint64_t bestSeed = 0;
    for (const auto& s : rs["scores"])
        if (s["score"].get<double>() > best) {
            best = s["score"].get<double>();
            bestSeed = s["seed"].get<uint64_t>();
        }
    EXPECT_EQ(rs["chosen_seed"].get<uint64_t>(), bestSeed);
    EXPECT_EQ(report["options"]["seed"].get<uint64_t>(), bestSeed);
    EXPECT_GE(bestSeed, 5u);
    EXPECT_LE(bestSeed, 7u);
    const json& q = report["quality"];
    EXPECT_NEAR(0.5 * (q["silhouette_iou"]["front"].get<double>() + q["silhouette_iou"]["side"].get<double>()) -
                    2.0 * q["end_pose_overlap_fraction"].get<double>(),
                best, 1e-9);
    // `designs` lists the same three, the chosen one kept, none a redesign (segment plans nothing).
    const json& ds = report["designs"];
    ASSERT_EQ(ds.size(), 3u);
    for (const auto& d : ds) {
        EXPECT_EQ(d["kept"].get<bool>(), d["seed"].get<uint64_t>() == bestSeed);
        EXPECT_FALSE(d["redesign"].get<bool>());
        EXPECT_FALSE(d.contains("colliding_samples"));
    }
    fs::remove_all(dir);
}

// Issue 13's goals on one scene, end to end: the placed chair (--refine place, resolution 48)
// reads as its target (mean front/side silhouette IoU at least 0.6), no part ends inside
// another (end-pose overlap at most 0.5 % and no pair deeper than the kerf), every group's
// move is solved, and the check finds the animation collision-free. (viewer.html is not
// asked for: the sanitizer build has no web viewer.)
TEST(Run, PlacedChairReadsAsAChairAndAnimatesCleanly) {
    const fs::path dir = testutil::tempDir("place");
    const std::string out = (dir / "out").string();
    const testutil::Run r = testutil::run(std::string(TRANSFORMABLE_CLI) + " run " +
                                          (fs::path(TRANSFORMABLE_SOURCE_DIR) / "scenes/board-chair/scene.json").string() +
                                          " --out " + out + " --resolution 48 --refine place --quiet");
    EXPECT_EQ(r.status, 0) << r.err;
    const json report = json::parse(testutil::readFile(fs::path(out) / "report.json"));
    const json& q = report["quality"];
    EXPECT_GE(0.5 * (q["silhouette_iou"]["front"].get<double>() + q["silhouette_iou"]["side"].get<double>()), 0.6);
    EXPECT_LE(q["end_pose_overlap_fraction"].get<double>(), 0.005);
    EXPECT_EQ(q["components_per_part"].get<int>(), 1);
    EXPECT_GE(q["source_surface_kept"].get<double>(), 0.995);
    const json& c = report["check"];
    EXPECT_TRUE(c["collision_free"].get<bool>());
    EXPECT_TRUE(c["end_pose_collision_free"].get<bool>());
    EXPECT_LE(c["end_pose_overlap_fraction"].get<double>(), 0.005);
    for (const auto& s : report["planning"]["segments"]) EXPECT_EQ(s["status"].get<std::string>(), "solved") << s["group"];
    fs::remove_all(dir);
}
