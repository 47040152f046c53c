#include "transformable/io/SceneIO.h"

#include "../JsonUtil.h"
#include "transformable/Error.h"
#include "transformable/io/MeshIO.h"
#include "transformable/io/SkeletonIO.h"

#include <filesystem>
#include <fstream>
#include <sys/stat.h>

namespace transformable::io {

using internal::json;
using internal::JsonObject;
namespace fs = std::filesystem;

namespace {

std::string resolve(const std::string& path, const std::string& baseDir) {
    if (path.empty() || fs::path(path).is_absolute()) return path;
    return (fs::path(baseDir) / path).lexically_normal().string();
}

void positive(const JsonObject& o, const char* key, double v, double hi) {
    if (!(v > 0.0) || v > hi) o.fail(o.keyPath(key), "must be greater than 0 and at most " + json(hi).dump());
}

// A named choice (Choices.h) at `key`, or `fallback`; a bad name fails naming the key.
template <class Parse>
auto choice(const JsonObject& o, const char* key, const char* fallback, Parse parse) {
    const std::string name = o.string(key, fallback);
    try {
        return parse(name);
    } catch (const std::invalid_argument& e) {
        o.fail(o.keyPath(key), e.what());
    }
}

// The "target" object: the target skeleton, model, turn, bone limit and included joints.
void readTarget(const JsonObject& top, const std::string& baseDir, Scene& s) {
    const JsonObject t = top.object("target");
    t.allowOnly({"skeleton", "model", "rotate_deg", "scale", "max_bones", "include"});
    s.target.skeleton = resolve(t.string("skeleton"), baseDir);
    if (s.target.skeleton.empty()) t.fail(t.keyPath("skeleton"), "must name the target skeleton");
    s.target.model = resolve(t.string("model", ""), baseDir);
    s.target.rotateDeg = t.vec3("rotate_deg", Vec3(0.0));
    if (t.has("scale") && t.at("scale").is_string()) {
        if (t.string("scale") != "fit") t.fail(t.keyPath("scale"), "expected a number or \"fit\", got \"" + t.string("scale") + "\"");
        if (s.target.model.empty()) t.fail(t.keyPath("scale"), "\"fit\" needs a target model");
        s.target.scaleFit = true;
    } else {
        s.target.scale = t.number("scale", 1.0);
        positive(t, "scale", s.target.scale, 100.0);
    }
    s.target.maxBones = t.integer("max_bones", 0, 0, 64);
    if (t.has("include")) {
        const json& inc = t.at("include");
        if (!inc.is_array()) t.fail(t.keyPath("include"), std::string("expected an array of joint names, got ") + inc.type_name());
        for (size_t i = 0; i < inc.size(); ++i) {
            if (!inc[i].is_string())
                t.fail(t.keyPath("include") + "[" + std::to_string(i) + "]", std::string("expected a string, got ") + inc[i].type_name());
            s.target.include.push_back(inc[i].get<std::string>());
        }
    }
}

// The optional "symmetry_plane" object: its normal (made unit) and point.
void readSymmetryPlane(const JsonObject& top, Scene& s) {
    if (!top.has("symmetry_plane")) return;
    const JsonObject p = top.object("symmetry_plane");
    p.allowOnly({"normal", "point"});
    if (p.has("normal")) {
        const Vec3 n = p.vec3("normal");
        const double len = glm::length(n);
        if (!(len > 1e-12)) p.fail(p.keyPath("normal"), "must not be the zero vector");
        s.planeNormal = n / len;
        s.planeNormalGiven = true;
    }
    if (p.has("point")) {
        s.planePoint = p.vec3("point");
        s.planePointGiven = true;
    }
}

// The top-level settings: resolution (or "auto") and voxel size, volume mode, sites, up
// axis, kerf, refinement and hollowing.
void readSettings(const JsonObject& top, Scene& s) {
    if (top.has("resolution") && top.value().at("resolution").is_string()) {
        if (top.string("resolution") != "auto")
            top.fail("resolution", "must be a whole number or \"auto\", got \"" + top.string("resolution") + "\"");
        s.resolutionAuto = true;
    } else {
        s.resolution = top.integer("resolution", 128, 8, 2048);
    }
    if (top.has("voxel_size")) {
        s.voxelSize = top.number("voxel_size");
        positive(top, "voxel_size", s.voxelSize, 1e12);
    }
    s.volume = choice(top, "volume", "exact", parseVolumeMode);
    s.sites = choice(top, "sites", "point", parseSiteKind);
    s.up = top.string("up", "y");
    if (s.up != "y" && s.up != "z") top.fail("up", "must be \"y\" or \"z\", got \"" + s.up + "\"");
    s.kerfVoxels = top.number("kerf", 1.0);
    if (s.kerfVoxels < 0.0 || s.kerfVoxels > 8.0) top.fail("kerf", "must be between 0 and 8 voxels");
    s.refine = choice(top, "refine", "place", parseRefinePreset);
    s.hollowVoxels = top.number("hollow", 1.0);
    if (s.hollowVoxels < -1.0 || s.hollowVoxels > 1000.0) top.fail("hollow", "must be between -1 (solid parts) and 1000 voxels");
    s.confineCost = top.number("confine", s.confineCost);
    s.clearKept = top.boolean("clear", s.clearKept);
    s.regionThickness = top.number("region_thickness", s.regionThickness);
    if (s.regionThickness < 0.0 || s.regionThickness > 10.0)
        top.fail("region_thickness", "must be between 0 (the nearest bone) and 10 times the target's depth");
    if (s.confineCost < -1.0 || s.confineCost > 1000.0) top.fail("confine", "must be between -1 (off) and 1000 per voxel");
    s.placementVariant = uint64_t(top.integer("placement_variant", 0, 0, 9007199254740991LL));
    s.unlockTries = int(top.integer("unlock_tries", s.unlockTries, 0, 1000));
}

// The optional "weights": a profile's name, or an object of a profile and weights that
// override its numbers.
void readWeights(const JsonObject& top, Scene& s) {
    if (top.has("weights") && top.at("weights").is_string()) {
        const std::string name = top.string("weights");
        if (name != "paper" && name != "design")
            top.fail("weights", "must be \"paper\", \"design\" or an object of weights, got \"" + name + "\"");
        s.weightProfile = parseWeightProfile(name);
    } else if (top.has("weights")) {
        const JsonObject w = top.object("weights");
        w.allowOnly({"profile", "w1", "w1p", "w2", "w3", "w4", "w4p", "w5", "w6", "w7"});
        if (w.has("profile")) s.weightProfile = choice(w, "profile", "paper", parseWeightProfile);
        ObjectiveWeights& d = s.weights;
        for (auto [key, value] : {std::pair<const char*, double*>{"w1", &d.w1}, {"w1p", &d.w1p}, {"w2", &d.w2},
                                  {"w3", &d.w3}, {"w4", &d.w4}, {"w4p", &d.w4p}, {"w5", &d.w5}, {"w6", &d.w6}, {"w7", &d.w7}}) {
            if (!w.has(key)) continue;
            *value = w.number(key, *value);
            if (*value < 0.0 || *value > 1e6) w.fail(w.keyPath(key), "must be between 0 and 1e6");
            s.weightOverrides.push_back(key);
        }
    }
}

// The optional "annealing" object.
void readAnnealing(const JsonObject& top, Scene& s) {
    if (!top.has("annealing")) return;
    const JsonObject a = top.object("annealing");
    a.allowOnly({"max_iterations", "energy_threshold", "seed", "move_radius"});
    s.annealing.maxIterations = a.integer("max_iterations", s.annealing.maxIterations, 1, 100000000);
    s.annealing.energyThreshold = a.number("energy_threshold", s.annealing.energyThreshold);
    s.annealing.seed = uint64_t(a.integer("seed", 1, 0, 9007199254740991LL));
    s.annealing.moveRadius = a.number("move_radius", s.annealing.moveRadius);
    positive(a, "move_radius", s.annealing.moveRadius, 1.0);
}

// The optional "planning" object.
void readPlanning(const JsonObject& top, Scene& s) {
    if (!top.has("planning")) return;
    const JsonObject p = top.object("planning");
    p.allowOnly({"eps_rotation_deg", "eps_length", "fps", "max_expansions", "attempts", "redesigns", "max_slide", "detach"});
    s.planning.epsRotationDeg = p.number("eps_rotation_deg", s.planning.epsRotationDeg);
    positive(p, "eps_rotation_deg", s.planning.epsRotationDeg, 180.0);
    s.planning.epsLength = p.number("eps_length", s.planning.epsLength);
    positive(p, "eps_length", s.planning.epsLength, 1.0);
    s.planning.fps = p.number("fps", s.planning.fps);
    positive(p, "fps", s.planning.fps, 1000.0);
    s.planning.maxExpansions = p.integer("max_expansions", s.planning.maxExpansions, 1, 100000000);
    s.planning.attempts = int(p.integer("attempts", s.planning.attempts, 1, 100));
    s.planning.redesigns = int(p.integer("redesigns", s.planning.redesigns, 0, 100));
    s.planning.maxSlide = p.number("max_slide", s.planning.maxSlide);
    if (!(s.planning.maxSlide >= 0.0 && s.planning.maxSlide <= 1.0))
        p.fail(p.keyPath("max_slide"), "must be at least 0 and at most 1");
    s.planning.detach = p.boolean("detach", s.planning.detach);
}

}  // namespace

Scene readScene(std::istream& in, const std::string& file, const std::string& baseDir) {
    const json doc = internal::parseJson(in, file);
    const JsonObject top(doc, "", file);
    top.allowOnly({"name", "source", "target", "symmetry_plane", "resolution", "voxel_size", "volume", "sites",
                   "kerf", "up", "refine", "hollow", "confine", "clear", "region_thickness", "placement_variant", "unlock_tries", "weights", "annealing", "planning"});
    Scene s;
    s.file = file;
    s.name = top.string("name", fs::path(baseDir).filename().string());
    s.source = resolve(top.string("source"), baseDir);
    if (s.source.empty()) top.fail("source", "must name the source model");
    readTarget(top, baseDir, s);
    readSymmetryPlane(top, s);
    readSettings(top, s);
    readWeights(top, s);
    readAnnealing(top, s);
    readPlanning(top, s);
    return s;
}

Scene readScene(const std::string& path) {
    struct stat st {};
    if (stat(path.c_str(), &st) != 0) throw InputError(path, "no such file");
    if (S_ISDIR(st.st_mode)) throw InputError(path, "is a folder, not a scene file");
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(path, "cannot open for reading");
    const std::string base = fs::absolute(fs::path(path)).parent_path().lexically_normal().string();
    return readScene(in, path, base);
}

json sceneToJson(const Scene& s) {
    json j;
    j["name"] = s.name;
    j["source"] = s.source;
    j["target"] = {{"skeleton", s.target.skeleton},
                   {"model", s.target.model},
                   {"rotate_deg", {s.target.rotateDeg.x, s.target.rotateDeg.y, s.target.rotateDeg.z}},
                   {"scale", s.target.scaleFit ? json("fit") : json(s.target.scale)},
                   {"max_bones", s.target.maxBones},
                   {"include", s.target.include}};
    json plane = {{"normal", {s.planeNormal.x, s.planeNormal.y, s.planeNormal.z}}};
    if (s.planePointGiven) plane["point"] = {s.planePoint.x, s.planePoint.y, s.planePoint.z};
    j["symmetry_plane"] = plane;
    if (s.resolutionAuto) j["resolution"] = "auto";
    else j["resolution"] = s.resolution;
    if (s.voxelSize > 0) j["voxel_size"] = s.voxelSize;
    j["volume"] = toString(s.volume);
    j["sites"] = toString(s.sites);
    j["kerf"] = s.kerfVoxels;
    j["refine"] = toString(s.refine);
    j["hollow"] = s.hollowVoxels;
    j["confine"] = s.confineCost;
    j["clear"] = s.clearKept;
    j["region_thickness"] = s.regionThickness;
    j["placement_variant"] = s.placementVariant;
    j["unlock_tries"] = s.unlockTries;
    j["up"] = s.up;
    const ObjectiveWeights w = effectiveWeights(s);
    j["weights"] = {{"profile", toString(s.weightProfile)}, {"w1", w.w1}, {"w1p", w.w1p}, {"w2", w.w2}, {"w3", w.w3},
                    {"w4", w.w4}, {"w4p", w.w4p}, {"w5", w.w5}, {"w6", w.w6}, {"w7", w.w7}};
    j["annealing"] = {{"max_iterations", s.annealing.maxIterations},
                      {"energy_threshold", s.annealing.energyThreshold},
                      {"seed", s.annealing.seed},
                      {"move_radius", s.annealing.moveRadius}};
    j["planning"] = {{"eps_rotation_deg", s.planning.epsRotationDeg},
                     {"eps_length", s.planning.epsLength},
                     {"fps", s.planning.fps},
                     {"max_expansions", s.planning.maxExpansions},
                     {"attempts", s.planning.attempts},
                     {"redesigns", s.planning.redesigns},
                     {"max_slide", s.planning.maxSlide},
                     {"detach", s.planning.detach}};
    return j;
}

SceneInputs loadSceneInputs(const Scene& scene) {
    SceneInputs in;
    MeshReadResult source = readMesh(scene.source);
    in.source = std::move(source.mesh);
    in.sourceMeshesInFile = source.meshesInFile;

    SkeletonReadResult sk = readSkeleton(scene.target.skeleton);
    in.targetFormat = sk.format;
    in.warnings = sk.warnings;
    in.importedRealBones = sk.skeleton.realBoneCount();
    if (!scene.target.include.empty()) applyInclude(sk.skeleton, scene.target.include, scene.file);
    if (scene.target.maxBones > 0) simplify(sk.skeleton, size_t(scene.target.maxBones));
    sk.skeleton.validate(scene.target.skeleton);
    in.target = std::move(sk.skeleton);

    if (!scene.target.model.empty()) {
        in.targetModel = readMesh(scene.target.model).mesh;
        in.hasTargetModel = true;
    }
    return in;
}

}  // namespace transformable::io
