// The output folder (io/DesignFolder.h): what writeDesignFolder writes reads back as the run
// made it, the check of the files agrees with the run's own, and an uncommitted folder
// leaves nothing. The board-chair at resolution 48 keeps a run to a few seconds.
#include "TestUtil.h"

#include "transformable/Error.h"
#include "transformable/Pipeline.h"
#include "transformable/io/DesignFolder.h"
#include "transformable/io/SceneIO.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <set>
#include <string>

using namespace transformable;
namespace fs = std::filesystem;

namespace {

PreparedScene chairAt48() {
    Scene sc = io::readScene(std::string(TRANSFORMABLE_SOURCE_DIR) + "/scenes/board-chair/scene.json");
    sc.resolution = 48;
    sc.annealing.maxIterations = 400;
    PrepareSceneOptions po;
    po.fidelity = false;
    return prepareScene(sc, po);
}

// Every file under `dir`, relative to it.
std::set<std::string> filesUnder(const fs::path& dir) {
    std::set<std::string> files;
    for (const auto& e : fs::recursive_directory_iterator(dir))
        if (e.is_regular_file()) files.insert(fs::relative(e.path(), dir).generic_string());
    return files;
}

// Writes `d` into `dir` as `run` (plan) or `segment` would.
io::DesignFolderResult writeFolder(const fs::path& dir, const PreparedScene& ps, const RunResult& d, bool plan) {
    io::OutputFolder out(dir.string(), false, {});
    out.open();
    io::DesignFolderOptions o;
    o.command = {"transformable", "test"};
    o.plan = plan;
    o.firstSeed = ps.scene.annealing.seed;
    io::DesignFolderResult r = io::writeDesignFolder(out, ps, d, o);
    out.commit();
    return r;
}

}  // namespace

TEST(DesignFolder, RunFolderReadsBackAsTheRunMadeIt) {
    const PreparedScene ps = chairAt48();
    const RunResult d = runDesign(ps);
    ASSERT_EQ(d.status, RunStatus::Done);
    const fs::path dir = testutil::tempDir("design-folder") / "run";
    const io::DesignFolderResult written = writeFolder(dir, ps, d, true);

    // report.json lists exactly the files in the folder.
    std::set<std::string> listed(written.files.begin(), written.files.end());
    EXPECT_EQ(listed, filesUnder(dir));
    for (const char* f : {"report.json", "transformation.glb", "transformed.glb", "parts.vdb", "masks.exr", "preview.png"})
        EXPECT_TRUE(listed.count(f)) << f;
    EXPECT_EQ(written.report["options"]["seed"].get<uint64_t>(), d.seed);
    EXPECT_EQ(written.report["check"]["collision_free"].get<bool>(), d.collisionFree());

    // The folder read back: the run's parts and animation.
    const io::DesignFolder back = io::readDesignFolder(dir.string());
    ASSERT_EQ(back.design.names, d.names);
    ASSERT_EQ(back.design.times.size(), d.animation.times.size());
    ASSERT_EQ(back.design.poses.size(), d.animation.poses.size());
    for (size_t k = 0; k < d.animation.times.size(); ++k) {
        EXPECT_NEAR(back.design.times[k], d.animation.times[k], 1e-6);
        for (size_t i = 0; i < d.names.size(); ++i) {
            const Vec3 p = d.tree.parts[i].pivot;
            const Vec3 a = back.design.poses[k][i].apply(p), b = d.animation.poses[k][i].apply(p);
            EXPECT_NEAR(glm::length(a - b), 0.0, 1e-5 * ps.prepared.ds) << "keyframe " << k << " part " << d.names[i];
        }
    }
    for (size_t i = 0; i < d.names.size(); ++i)
        EXPECT_EQ(back.design.parts.meshes[i].triangles.size(), d.parts.meshes[i].triangles.size()) << d.names[i];
    EXPECT_EQ(back.metadata.at("transformable/scene"), ps.scene.name);

    // The check of the files alone agrees with the run's check, and rewrites report.json.
    const io::FolderCheck fc = io::checkDesignFolder(dir.string());
    EXPECT_EQ(fc.check.collisionFree, d.animation.check.collisionFree);
    EXPECT_EQ(fc.check.collisions, d.animation.check.collisions);
    EXPECT_EQ(fc.endPose.collisionFree(), d.endPose.collisionFree());
    EXPECT_EQ(filesUnder(dir), listed);  // nothing left beside report.json
    fs::remove_all(dir.parent_path());
}

TEST(DesignFolder, SegmentFolderHasNoAnimationAndCannotBeChecked) {
    const PreparedScene ps = chairAt48();
    RunOptions o;
    o.plan = false;
    const RunResult d = runDesign(ps, o);
    const fs::path dir = testutil::tempDir("design-folder") / "segment";
    const io::DesignFolderResult written = writeFolder(dir, ps, d, false);
    const std::set<std::string> files = filesUnder(dir);
    EXPECT_EQ(std::set<std::string>(written.files.begin(), written.files.end()), files);
    EXPECT_FALSE(files.count("transformation.glb"));
    EXPECT_EQ(files.count("parts/" + d.names.front() + ".obj"), 1u);
    EXPECT_FALSE(written.report.contains("planning"));
    EXPECT_THROW(io::checkDesignFolder(dir.string()), InputError);
    EXPECT_THROW(io::readDesignFolder(dir.string()), InputError);
    fs::remove_all(dir.parent_path());
}

TEST(DesignFolder, UncommittedFolderLeavesNothingAndInputsAreRefused) {
    const fs::path parent = testutil::tempDir("design-folder");
    {
        io::OutputFolder out((parent / "out").string(), false, {});
        out.open();
        testutil::writeFile(out.path("half-written.txt"), "x");
        EXPECT_TRUE(fs::exists(out.path("half-written.txt")));
    }  // destroyed without commit
    EXPECT_TRUE(fs::is_empty(parent));

    fs::create_directories(parent / "exists");
    EXPECT_THROW(io::OutputFolder((parent / "exists").string(), false, {}), InputError);
    EXPECT_NO_THROW(io::OutputFolder((parent / "exists").string(), true, {}));
    const std::string input = (parent / "exists" / "scene.json").string();
    EXPECT_THROW(io::OutputFolder((parent / "exists").string(), true, {input}), InputError);
    fs::remove_all(parent);
}
