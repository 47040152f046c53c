#include "TestUtil.h"
#include "transformable/Animate.h"
#include "transformable/Error.h"
#include "transformable/io/SceneIO.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sstream>

using namespace transformable;
using nlohmann::json;

namespace {

Scene parse(const json& j) {
    std::istringstream in(j.dump());
    return io::readScene(in, "/scenes/demo/scene.json", "/scenes/demo");
}

std::string error(const std::string& text) {
    std::istringstream in(text);
    try {
        io::readScene(in, "scene.json", "/scenes/demo");
    } catch (const InputError& e) {
        EXPECT_EQ(e.file(), "scene.json");
        return e.what();
    }
    return "";
}

json minimal() { return {{"source", "board.obj"}, {"target", {{"skeleton", "chair.skeleton.json"}}}}; }

}  // namespace

TEST(Scene, DefaultsAndRelativePaths) {
    const Scene s = parse(minimal());
    EXPECT_EQ(s.name, "demo");
    EXPECT_EQ(s.source, "/scenes/demo/board.obj");
    EXPECT_EQ(s.target.skeleton, "/scenes/demo/chair.skeleton.json");
    EXPECT_EQ(s.target.model, "");
    EXPECT_EQ(s.resolution, 128);
    EXPECT_EQ(s.volume, VolumeMode::Exact);
    EXPECT_EQ(s.sites, SiteKind::Point);
    EXPECT_DOUBLE_EQ(s.weights.w1, 1.6);
    EXPECT_DOUBLE_EQ(s.weights.w1p, 2.0);
    EXPECT_DOUBLE_EQ(s.weights.w4, 3.2);
    EXPECT_DOUBLE_EQ(s.weights.w4p, 1.1);
    EXPECT_DOUBLE_EQ(s.weights.w5, 1.2);
    EXPECT_EQ(s.annealing.maxIterations, 4000);
    EXPECT_EQ(s.annealing.seed, 1u);
    EXPECT_DOUBLE_EQ(s.planning.epsRotationDeg, 30.0);
    EXPECT_EQ(s.planning.maxExpansions, AnimateOptions{}.planner.maxIterations);  // one default
    EXPECT_EQ(s.planning.attempts, AnimateOptions{}.attempts);
    EXPECT_FALSE(s.planeNormalGiven);
    EXPECT_EQ(upAxis(s), Vec3(0, 1, 0));
    json z = minimal();
    z["up"] = "z";
    EXPECT_EQ(upAxis(parse(z)), Vec3(0, 0, 1));
}

TEST(Scene, FullDesignExample) {
    json j = json::parse(R"({
      "name": "board-chair",
      "source": "board.obj",
      "target": {"skeleton": "chair.skeleton.json", "model": "../shared/chair.obj", "rotate_deg": [0, 90, 0],
                 "scale": 1.2},
      "symmetry_plane": {"normal": [2, 0, 0], "point": [0.5, 0, 0]},
      "resolution": 96,
      "volume": "bbox",
      "weights": {"w1": 1.6, "w1p": 2.0, "w2": 1.0, "w3": 1.7, "w4": 3.2, "w4p": 1.1, "w5": 0.5},
      "annealing": {"max_iterations": 300, "energy_threshold": 0.1, "seed": 7},
      "planning": {"eps_rotation_deg": 20, "eps_length": 0.1, "fps": 24, "max_expansions": 500,
                   "attempts": 3, "redesigns": 0, "max_slide": 0.25}
    })");
    const Scene s = parse(j);
    EXPECT_EQ(s.target.model, "/scenes/shared/chair.obj");
    EXPECT_EQ(s.target.rotateDeg, Vec3(0, 90, 0));
    EXPECT_DOUBLE_EQ(s.target.scale, 1.2);
    EXPECT_TRUE(s.planeNormalGiven);
    EXPECT_EQ(s.planeNormal, Vec3(1, 0, 0));
    EXPECT_EQ(s.planePoint, Vec3(0.5, 0, 0));
    EXPECT_EQ(s.resolution, 96);
    EXPECT_EQ(s.volume, VolumeMode::BoundingBox);
    EXPECT_DOUBLE_EQ(s.weights.w5, 0.5);
    EXPECT_EQ(s.annealing.seed, 7u);
    EXPECT_DOUBLE_EQ(s.planning.fps, 24.0);
    EXPECT_EQ(s.planning.maxExpansions, 500);
    // The writer's output reads back to the same scene.
    std::istringstream in(io::sceneToJson(s).dump());
    const Scene t = io::readScene(in, "again.json", "/elsewhere");
    EXPECT_EQ(t.source, s.source);
    EXPECT_EQ(t.annealing.seed, s.annealing.seed);
    EXPECT_EQ(t.planePoint, s.planePoint);
    EXPECT_EQ(t.planning.maxExpansions, 500);
    EXPECT_EQ(t.planning.attempts, 3);
    EXPECT_EQ(t.planning.redesigns, 0);
    EXPECT_DOUBLE_EQ(t.planning.maxSlide, 0.25);
    EXPECT_DOUBLE_EQ(parse(minimal()).planning.maxSlide, 0.3);
    EXPECT_DOUBLE_EQ(t.target.scale, 1.2);
    EXPECT_DOUBLE_EQ(parse(minimal()).target.scale, 1.0);
    EXPECT_FALSE(parse(minimal()).target.scaleFit);
    // "fit" reads as the search and writes back as itself.
    j["target"]["scale"] = "fit";
    const Scene fit = parse(j);
    EXPECT_TRUE(fit.target.scaleFit);
    EXPECT_EQ(io::sceneToJson(fit)["target"]["scale"], "fit");
    // "clear" (on by default) reads and writes back as a boolean, and nothing else passes.
    EXPECT_TRUE(parse(minimal()).clearKept);
    j["clear"] = false;
    const Scene kept = parse(j);
    EXPECT_FALSE(kept.clearKept);
    EXPECT_EQ(io::sceneToJson(kept)["clear"], false);
    j["clear"] = "no";
    EXPECT_NE(error(j.dump()).find("clear"), std::string::npos);
    j["clear"] = true;
    // "region_thickness" (0.5 by default) reads and writes back, within 0 to 10.
    EXPECT_DOUBLE_EQ(parse(minimal()).regionThickness, 0.5);
    j["region_thickness"] = 1.0;
    const Scene whole = parse(j);
    EXPECT_DOUBLE_EQ(whole.regionThickness, 1.0);
    EXPECT_DOUBLE_EQ(io::sceneToJson(whole)["region_thickness"].get<double>(), 1.0);
    j["region_thickness"] = -0.5;
    EXPECT_NE(error(j.dump()).find("region_thickness: must be between 0"), std::string::npos);
    j["region_thickness"] = "deep";
    EXPECT_NE(error(j.dump()).find("region_thickness"), std::string::npos);
}

TEST(Scene, UnknownKeysAndWrongTypesNameTheKeyPath) {
    json j = minimal();
    j["annealing"] = {{"seeed", 3}};
    EXPECT_NE(error(j.dump()).find("annealing.seeed: unknown key"), std::string::npos);

    j = minimal();
    j["resolutoin"] = 64;
    EXPECT_NE(error(j.dump()).find("resolutoin: unknown key"), std::string::npos);

    j = minimal();
    j["target"]["rotate_deg"] = {0, "ninety", 0};
    EXPECT_NE(error(j.dump()).find("target.rotate_deg[1]: expected a number, got string"), std::string::npos);

    j = minimal();
    j["target"]["scale"] = "big";
    EXPECT_NE(error(j.dump()).find("target.scale: expected a number or \"fit\", got \"big\""), std::string::npos);
    j = minimal();
    j["target"]["scale"] = "fit";
    EXPECT_NE(error(j.dump()).find("target.scale: \"fit\" needs a target model"), std::string::npos);

    for (double bad : {-0.1, 1.5}) {
        j = minimal();
        j["planning"] = {{"max_slide", bad}};
        EXPECT_NE(error(j.dump()).find("planning.max_slide: must be at least 0 and at most 1"), std::string::npos) << bad;
    }

    for (double bad : {0.0, -1.0, 1000.0}) {
        j = minimal();
        j["target"]["scale"] = bad;
        EXPECT_NE(error(j.dump()).find("target.scale: must be greater than 0 and at most 100"), std::string::npos) << bad;
    }

    j = minimal();
    j["weights"] = {{"w2", "heavy"}};
    EXPECT_NE(error(j.dump()).find("weights.w2: expected a number"), std::string::npos);

    j = minimal();
    j["volume"] = "approximate";
    EXPECT_NE(error(j.dump()).find("volume: must be \"exact\" or \"bbox\""), std::string::npos);

    j = minimal();
    j.erase("source");
    EXPECT_NE(error(j.dump()).find("source: required key is missing"), std::string::npos);

    j = minimal();
    j["symmetry_plane"] = {{"normal", {0, 0, 0}}};
    EXPECT_NE(error(j.dump()).find("symmetry_plane.normal: must not be the zero vector"), std::string::npos);

    EXPECT_NE(error("[1, 2]").find("expected an object"), std::string::npos);
}

TEST(Scene, AbsurdValuesAreRejected) {
    for (const json& bad : {json{{"resolution", -5}}, json{{"resolution", 100000}}, json{{"resolution", 12.5}},
                            json{{"annealing", {{"max_iterations", 0}}}}, json{{"planning", {{"fps", 0}}}},
                            json{{"planning", {{"max_expansions", 0}}}}, json{{"planning", {{"max_expansions", 2.5}}}},
                            json{{"weights", {{"w1", -1}}}}, json{{"kerf", 100}}, json{{"voxel_size", -0.1}}}) {
        json j = minimal();
        j.update(bad);
        EXPECT_FALSE(error(j.dump()).empty()) << bad.dump();
    }
    // NaN is not JSON; the parser reports where.
    const std::string nan = error("{\"source\": \"a.obj\",\n \"resolution\": NaN}");
    EXPECT_NE(nan.find("line 2, column"), std::string::npos) << nan;
}

TEST(Scene, MissingAndFolderScenes) {
    EXPECT_THROW(io::readScene("/nonexistent/scene.json"), InputError);
    const auto dir = testutil::tempDir("scenedir");
    try {
        io::readScene(dir.string());
        ADD_FAILURE();
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("folder"), std::string::npos);
    }
    std::filesystem::remove_all(dir);
}

TEST(Scene, RefineHollowAndWeightProfiles) {
    const Scene d = parse(minimal());
    EXPECT_EQ(d.refine, RefinePreset::Place);
    EXPECT_EQ(d.hollowVoxels, 1.0);
    EXPECT_EQ(d.weightProfile, WeightProfile::Paper);
    const ObjectiveWeights paper = effectiveWeights(d);
    EXPECT_EQ(paper.w2, 1.0);
    EXPECT_EQ(paper.w3, 1.7);
    EXPECT_EQ(paper.w6, 0.0);

    json j = minimal();
    j["refine"] = "icm";
    j["hollow"] = 2.5;
    j["weights"] = {{"profile", "design"}, {"w5", 0.5}};
    const Scene s = parse(j);
    EXPECT_EQ(s.refine, RefinePreset::Icm);
    EXPECT_EQ(s.hollowVoxels, 2.5);
    const ObjectiveWeights w = effectiveWeights(s);
    EXPECT_EQ(w.w5, 0.5);                             // the scene's number over the profile's
    EXPECT_EQ(w.w2, weightsFor(WeightProfile::Design).w2);  // the profile's numbers otherwise
    EXPECT_GT(w.w6, 0.0);
    // The written scene reads back to the same weights.
    const Scene back = parse(io::sceneToJson(s));
    EXPECT_EQ(effectiveWeights(back).w5, 0.5);
    EXPECT_EQ(effectiveWeights(back).w6, w.w6);

    EXPECT_EQ(d.placementVariant, 0u);
    j["placement_variant"] = 7;
    EXPECT_EQ(parse(io::sceneToJson(parse(j))).placementVariant, 7u);
    EXPECT_NE(error(R"({"source": "a.obj", "target": {"skeleton": "b.json"}, "placement_variant": -1})").find("placement_variant"),
              std::string::npos);

    EXPECT_NE(error(R"({"source": "a.obj", "target": {"skeleton": "b.json"}, "refine": "graphcut"})").find("refine"), std::string::npos);
    EXPECT_NE(error(R"({"source": "a.obj", "target": {"skeleton": "b.json"}, "hollow": -3})").find("hollow"), std::string::npos);
    EXPECT_EQ(d.confineCost, 20.0);
    j["confine"] = -1;  // off
    EXPECT_EQ(parse(io::sceneToJson(parse(j))).confineCost, -1.0);
    j["confine"] = 50;
    EXPECT_EQ(parse(io::sceneToJson(parse(j))).confineCost, 50.0);
    EXPECT_NE(error(R"({"source": "a.obj", "target": {"skeleton": "b.json"}, "confine": -2})").find("confine"), std::string::npos);
    EXPECT_NE(error(R"({"source": "a.obj", "target": {"skeleton": "b.json"}, "weights": "fancy"})").find("weights"), std::string::npos);
}

TEST(Scene, ResolutionAuto) {
    const std::string base = "{\"source\": \"a.obj\", \"target\": {\"skeleton\": \"t.json\"}, ";
    std::istringstream a(base + "\"resolution\": \"auto\"}");
    const transformable::Scene s = transformable::io::readScene(a, "a.json", "/tmp");
    EXPECT_TRUE(s.resolutionAuto);
    EXPECT_EQ(transformable::io::sceneToJson(s)["resolution"], "auto");
    std::istringstream n(base + "\"resolution\": 96}");
    const transformable::Scene t = transformable::io::readScene(n, "n.json", "/tmp");
    EXPECT_FALSE(t.resolutionAuto);
    EXPECT_EQ(transformable::io::sceneToJson(t)["resolution"], 96);
    std::istringstream bad(base + "\"resolution\": \"fine\"}");
    try {
        transformable::io::readScene(bad, "bad.json", "/tmp");
        FAIL() << "expected an InputError";
    } catch (const transformable::InputError& e) {
        EXPECT_EQ(e.file(), "bad.json");
        EXPECT_NE(std::string(e.what()).find("resolution: must be a whole number or \"auto\""), std::string::npos) << e.what();
    }
}
