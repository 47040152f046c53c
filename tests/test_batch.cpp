// `batch` (sharded, resuming, failure-tolerant) and `summarize`.
#include "TestUtil.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <string>
#include <tuple>
#include <utility>
#include <vector>

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

const std::string kCli = TRANSFORMABLE_CLI;

fs::path writeManifest(const fs::path& dir) {
    const std::string scenes = (fs::path(TRANSFORMABLE_SOURCE_DIR) / "scenes").string();
    const json m = {{"jobs", json::array({
        {{"scene", scenes + "/board-chair/scene.json"}, {"out", "chair"}, {"verb", "segment"},
         {"options", {{"seed", 1}, {"iterations", 60}, {"resolution", 24}}}},
        {{"scene", scenes + "/cylinder-toy/scene.json"}, {"out", "toy-bbox"}, {"verb", "segment"},
         {"options", {{"seed", 2}, {"iterations", 60}, {"resolution", 24}, {"volume", "bbox"}}}},
        {{"scene", "missing/scene.json"}, {"out", "broken"}},
        {{"scene", scenes + "/board-chair/scene.json"}, {"out", "chair-naive"}, {"verb", "segment"},
         {"options", {{"method", "naive"}, {"resolution", 24}}}},
    })}};
    testutil::writeFile(dir / "manifest.json", m.dump());
    return dir / "manifest.json";
}

}  // namespace

TEST(Batch, RunsResumesAndSurvivesAFailedJob) {
    const fs::path dir = testutil::tempDir("batch");
    const std::string manifest = writeManifest(dir).string(), out = (dir / "out").string();
    const testutil::Run first = testutil::run(kCli + " batch " + manifest + " --out " + out);
    EXPECT_EQ(first.status, 1) << first.err;  // one job failed, the others ran
    for (const char* job : {"chair", "toy-bbox", "chair-naive"}) EXPECT_TRUE(fs::exists(fs::path(out) / job / "report.json")) << job;
    EXPECT_FALSE(fs::exists(fs::path(out) / "broken"));
    EXPECT_NE(first.err.find("missing/scene.json: no such file"), std::string::npos) << first.err;
    const auto stamp = fs::last_write_time(fs::path(out) / "chair" / "report.json");
    const testutil::Run again = testutil::run(kCli + " batch " + manifest + " --out " + out);
    EXPECT_NE(again.err.find("3 skipped"), std::string::npos) << again.err;
    EXPECT_EQ(fs::last_write_time(fs::path(out) / "chair" / "report.json"), stamp);

    // Summary: one row per report, with the options and figures.
    const testutil::Run csv = testutil::run(kCli + " summarize " + out);
    ASSERT_EQ(csv.status, 0) << csv.err;
    EXPECT_EQ(std::count(csv.out.begin(), csv.out.end(), '\n'), 4);  // header + 3 runs
    EXPECT_EQ(csv.out.rfind("run,scene,method,volume,seed", 0), 0u) << csv.out;
    EXPECT_NE(csv.out.find("toy-bbox,cylinder-toy,sa,bbox,2,24"), std::string::npos) << csv.out;
    EXPECT_NE(csv.out.find("chair-naive,board-chair,naive,exact"), std::string::npos) << csv.out;
    const testutil::Run md = testutil::run(kCli + " summarize " + out + " --format md");
    EXPECT_EQ(md.out.rfind("| run | scene |", 0), 0u) << md.out;
    fs::remove_all(dir);
}

// A run whose check finds collisions writes its results, but it made no collision-free design:
// the batch fails, and `summarize` shows why.
TEST(Batch, ARunThatCollidesFailsTheBatch) {
    const fs::path dir = testutil::tempDir("batch-collides");
    const std::string scenes = std::string(TRANSFORMABLE_SOURCE_DIR) + "/scenes";
    // The paper's one-level method: its transformed pose overlaps, which the check counts.
    const json m = {{"jobs", json::array({{{"scene", scenes + "/cylinder-toy/scene.json"}, {"out", "toy"}, {"verb", "run"},
                                           {"options", {{"iterations", 60}, {"resolution", 24}, {"refine", "none"}}}}})}};
    testutil::writeFile(dir / "manifest.json", m.dump());
    const std::string out = (dir / "out").string();
    const testutil::Run r = testutil::run(kCli + " batch " + (dir / "manifest.json").string() + " --out " + out);
    EXPECT_EQ(r.status, 1) << r.err;
    EXPECT_NE(r.err.find("toy: failed: the check found collisions"), std::string::npos) << r.err;
    const json report = json::parse(testutil::readFile(fs::path(out) / "toy" / "report.json"));
    EXPECT_FALSE(report["check"]["collision_free"].get<bool>());
    EXPECT_GT(report["check"]["collisions"].get<size_t>(), 0u);
    const testutil::Run csv = testutil::run(kCli + " summarize " + out);
    ASSERT_EQ(csv.status, 0) << csv.err;
    EXPECT_NE(csv.out.find("collision_free"), std::string::npos) << csv.out;
    EXPECT_NE(csv.out.find("false"), std::string::npos) << csv.out;
    fs::remove_all(dir);
}

TEST(Batch, ShardsPartitionTheJobs) {
    const fs::path dir = testutil::tempDir("shards");
    const std::string manifest = writeManifest(dir).string();
    const std::string a = (dir / "a").string(), b = (dir / "b").string();
    testutil::run(kCli + " batch " + manifest + " --out " + a + " --shard 0/2 --quiet");
    testutil::run(kCli + " batch " + manifest + " --out " + b + " --shard 1/2 --quiet");
    EXPECT_TRUE(fs::exists(fs::path(a) / "chair" / "report.json"));         // job 0
    EXPECT_TRUE(fs::exists(fs::path(b) / "toy-bbox" / "report.json"));      // job 1
    EXPECT_TRUE(fs::exists(fs::path(b) / "chair-naive" / "report.json"));   // job 3
    EXPECT_FALSE(fs::exists(fs::path(a) / "toy-bbox"));
    EXPECT_FALSE(fs::exists(fs::path(b) / "chair"));
    const testutil::Run bad = testutil::run(kCli + " batch " + manifest + " --out " + a + " --shard 2/2");
    EXPECT_EQ(bad.status, 2);
    EXPECT_NE(bad.err.find("--shard"), std::string::npos);
    fs::remove_all(dir);
}

// A named choice the manifest misspells fails the manifest, naming the job's option; it
// does not run as the default.
TEST(Batch, ManifestChoicesAreChecked) {
    const fs::path dir = testutil::tempDir("choices");
    const std::string scene = (fs::path(TRANSFORMABLE_SOURCE_DIR) / "scenes" / "board-chair" / "scene.json").string();
    for (const auto& [key, value] : std::vector<std::pair<std::string, std::string>>{
             {"volume", "box"}, {"method", "annealing"}, {"sites", "points"}}) {
        const json m = {{"jobs", json::array({{{"scene", scene}, {"out", "j"}, {"verb", "segment"},
                                               {"options", {{key, value}}}}})}};
        testutil::writeFile(dir / "manifest.json", m.dump());
        const testutil::Run r = testutil::run(kCli + " batch " + (dir / "manifest.json").string() + " --out " +
                                              (dir / "out").string() + " --quiet");
        EXPECT_EQ(r.status, 2) << key;
        EXPECT_NE(r.err.find("got \"" + value + "\""), std::string::npos) << r.err;
        EXPECT_FALSE(fs::exists(dir / "out" / "j" / "report.json")) << key;
    }
    // A number out of its range, and an option no flag has, fail the manifest too.
    for (const auto& [key, value, says] : std::vector<std::tuple<std::string, json, std::string>>{
             {"redesigns", 101, "options.redesigns: must be from 0 to 100"},
             {"redesign", 1, "options.redesign: unknown option"},
             {"target_scale", 0, "options.target_scale: expected a number from 0.01 to 100 or \"fit\""}}) {
        const json m = {{"jobs", json::array({{{"scene", scene}, {"out", "j"}, {"options", {{key, value}}}}})}};
        testutil::writeFile(dir / "manifest.json", m.dump());
        const testutil::Run r = testutil::run(kCli + " batch " + (dir / "manifest.json").string() + " --out " +
                                              (dir / "out").string() + " --quiet");
        EXPECT_EQ(r.status, 2) << key;
        EXPECT_NE(r.err.find(says), std::string::npos) << r.err;
        EXPECT_FALSE(fs::exists(dir / "out" / "j" / "report.json")) << key;
    }
    fs::remove_all(dir);
}
