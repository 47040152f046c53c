// The segment, run and check verbs.
#include "Commands.h"

#include "transformable/Error.h"
#include "transformable/Pipeline.h"
#include "transformable/Prepare.h"
#include "transformable/Animate.h"
#include "transformable/CheckAnimation.h"
#include "transformable/ExtractParts.h"
#include "transformable/io/GltfIO.h"
#include "transformable/io/ImageIO.h"
#include "transformable/io/ViewerIO.h"
#include "transformable/Pictures.h"
#include "transformable/Quality.h"
#include "transformable/Segment.h"
#include "transformable/PaperFigures.h"
#include "transformable/Version.h"
#include "transformable/Volume.h"
#include "transformable/Voxelize.h"
#include "transformable/io/MeshIO.h"
#include "transformable/io/SceneIO.h"
#include "transformable/io/SkeletonIO.h"

#include <CLI/CLI.hpp>
#include <tbb/global_control.h>
#include <nlohmann/json.hpp>

#include <atomic>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <unistd.h>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iomanip>
#include <limits>
#include <iostream>
#include <sstream>

namespace tf = transformable;
using nlohmann::json;


namespace transformable::cli {

namespace {

class OutputFolder {
public:
    // Refuses a folder that exists (without `force`) or that holds one of `inputs`.
    OutputFolder(const std::string& dir, bool force, const std::vector<std::string>& inputs) : dir_(dir), force_(force) {
        namespace fs = std::filesystem;
        const fs::path target = fs::weakly_canonical(fs::absolute(fs::path(dir_)));
        for (const std::string& in : inputs) {
            if (in.empty()) continue;
            const fs::path p = fs::weakly_canonical(fs::absolute(fs::path(in)));
            const auto rel = p.lexically_relative(target);
            if (!rel.empty() && *rel.begin() != "..")
                throw tf::InputError(dir_, "the output folder would overwrite the input '" + in + "'");
        }
        if (fs::exists(dir_) && !force_)
            throw tf::InputError(dir_, "output folder exists (use --force to replace it)");
    }
    // Creates the hidden folder beside DIR that the results go to until commit().
    void open() {
        namespace fs = std::filesystem;
        const fs::path parent = fs::absolute(fs::path(dir_)).parent_path();
        std::error_code ec;
        fs::create_directories(parent, ec);
        tmp_ = (parent / ("." + fs::path(dir_).filename().string() + ".partial-" + std::to_string(::getpid()))).string();
        fs::remove_all(tmp_, ec);
        if (!fs::create_directories(tmp_, ec) || ec) throw tf::RuntimeFailure(dir_, "cannot create the output folder");
    }
    ~OutputFolder() {
        if (!committed_ && !tmp_.empty()) {
            std::error_code ec;
            std::filesystem::remove_all(tmp_, ec);
        }
    }
    std::string path(const std::string& name) const { return (std::filesystem::path(tmp_) / name).string(); }
    void commit() {
        namespace fs = std::filesystem;
        std::error_code ec;
        if (fs::exists(dir_)) fs::remove_all(dir_, ec);
        fs::rename(tmp_, dir_, ec);
        if (ec) throw tf::RuntimeFailure(dir_, "cannot move the results into place: " + ec.message());
        committed_ = true;
    }

private:
    std::string dir_, tmp_;
    bool force_;
    bool committed_ = false;
};

// report.json `planning.attempts`: each whole level-2 plan animate() made, and which it kept.
json attemptsJson(const tf::Animation& anim) {
    json list = json::array();
    for (size_t k = 0; k < anim.attempts.size(); ++k) {
        const tf::AnimationAttempt& at = anim.attempts[k];
        list.push_back({{"seed", at.seed},
                        {"colliding_samples", at.collidingSamples},
                        {"unsolved_moves", at.unsolvedMoves},
                        {"seconds", at.seconds},
                        {"kept", int(k) == anim.kept}});
    }
    return list;
}

// report.json `check`: every sampled frame, both ends of every move included (decision 13).
json checkJson(const tf::CheckResult& c, const std::vector<std::string>& names, const std::string& method) {
    json first = json::array();
    for (const auto& f : c.first)
        first.push_back({{"time", f.first}, {"parts", {names[size_t(f.second.first)], names[size_t(f.second.second)]}}});
    return {{"collision_free", c.collisionFree},
            {"collisions", c.collisions},
            {"in_path_collisions", c.inPathCollisions},
            {"end_collisions", c.endCollisions},
            {"frames_checked", c.framesChecked},
            {"resample_factor", tf::kCheckSettings.resampleFactor},
            {"peeled_layers", tf::kCheckSettings.peeledLayers},
            {"method", method},
            {"first_collisions", first}};
}

std::string checkSummary(const tf::CheckResult& c) {
    if (c.collisionFree) return "collision-free";
    return std::to_string(c.collisions) + " colliding samples (" + std::to_string(c.inPathCollisions) + " inside moves, " +
           std::to_string(c.endCollisions) + " at their ends)";
}

// The end pose's figures in report.json `check` (docs/design.md decision 12).
void addEndPose(json& check, const tf::PoseOverlap& p) {
    check["end_pose_overlap_fraction"] = p.overlapFraction;
    check["max_penetration_voxels"] = p.maxPenetrationVoxels;
    check["end_pose_overlapping_pairs"] = p.overlappingPairs;
    check["end_pose_collision_free"] = p.collisionFree();
}

// The default of --threads: SLURM_CPUS_PER_TASK, when it is a positive whole number (the CPUs a
// Slurm task was given; without a cgroup or an affinity mask TBB would start a worker per core
// of the node), else 0: all cores. Any other value is ignored, with no error.
int threadsFromEnvironment() {
    const char* v = std::getenv("SLURM_CPUS_PER_TASK");
    if (v == nullptr || *v == '\0') return 0;
    long long n = 0;
    for (const char* c = v; *c; ++c) {
        if (*c < '0' || *c > '9') return 0;
        n = n * 10 + (*c - '0');
        if (n > 65536) return 0;
    }
    return int(n);
}

// The scene with the command line's overrides. The flags' names were checked by CLI11 (or
// the manifest reader); they are parsed once here.
tf::Scene sceneFromArgs(const SegmentArgs& a) {
    tf::Scene scene = tf::io::readScene(a.scene);
    if (a.seed >= 0) scene.annealing.seed = uint64_t(a.seed);
    if (a.iterations > 0) scene.annealing.maxIterations = a.iterations;
    if (a.resolution > 0 || a.resolutionAuto) {
        scene.resolution = a.resolution > 0 ? a.resolution : scene.resolution;
        scene.resolutionAuto = a.resolutionAuto;
        scene.voxelSize = 0.0;
    }
    if (!a.volume.empty()) scene.volume = tf::parseVolumeMode(a.volume);
    if (!a.sites.empty()) scene.sites = tf::parseSiteKind(a.sites);
    if (!a.refine.empty()) scene.refine = tf::parseRefinePreset(a.refine);
    if (!a.weights.empty()) scene.weightProfile = tf::parseWeightProfile(a.weights);
    if (a.hollow >= -1.0) scene.hollowVoxels = a.hollow;
    if (a.redesigns >= 0) scene.planning.redesigns = a.redesigns;
    return scene;
}

// The annealer's progress line on stderr, with its ETA; the stage lines start on a new line.
class ProgressLine {
public:
    explicit ProgressLine(bool quiet) : quiet_(quiet) {}
    bool segment(const tf::SegmentProgress& p) {
        if (!quiet_ && (p.seconds - lastPrint_ >= 0.25 || p.iteration == p.maxIterations)) {
            lastPrint_ = p.seconds;
            const double eta = p.seconds / double(p.iteration) * double(p.maxIterations - p.iteration);
            std::fprintf(stderr, "\rsegment: iteration %lld/%lld  energy %.4f  best %.4f  temperature %.3f  ETA %.0f s   ",
                         p.iteration, p.maxIterations, p.energy, p.best, p.temperature, eta);
            std::fflush(stderr);
            open_ = true;
        }
        if (p.iteration <= 1) lastPrint_ = -1.0;
        return !gInterrupted.load();
    }
    void line(const std::string& text) {
        if (quiet_) return;
        if (open_) std::fprintf(stderr, "\n");
        open_ = false;
        std::cerr << text << std::endl;
    }

private:
    bool quiet_;
    bool open_ = false;
    double lastPrint_ = -1.0;
};

// What every output file records of the run.
struct Provenance {
    std::string version;     // TRANSFORMABLE_VERSION+commit
    json gltf;               // glTF asset extras
    std::map<std::string, std::string> image;  // EXR and PNG metadata
};

Provenance provenanceOf(const tf::Scene& scene, tf::SegmentMethod method) {
    Provenance p;
    p.version = std::string(TRANSFORMABLE_VERSION) + "+" + TRANSFORMABLE_GIT_COMMIT;
    const json options = {{"generator", "transformable " + p.version},
                          {"scene", scene.name},
                          {"seed", scene.annealing.seed},
                          {"resolution", scene.resolution},
                          {"volume", tf::toString(scene.volume)},
                          {"method", tf::toString(method)}};
    p.gltf = options;
    if (scene.up != "y") p.gltf["source_to_gltf"] = tf::io::sourceToGltf(scene.up);
    p.image = {{"transformable/version", p.version},
               {"transformable/scene", scene.name},
               {"transformable/seed", std::to_string(scene.annealing.seed)},
               {"transformable/options", options.dump()}};
    return p;
}

// parts/*.obj, parts.vdb, skeleton.json and energy.csv; returns report.json `parts`.
json writeDesignFiles(const OutputFolder& out, const tf::PreparedScene& ps, const tf::RunResult& d,
                      const Provenance& pv, std::vector<std::string>& files) {
    std::filesystem::create_directories(out.path("parts"));
    json partList = json::array();
    for (size_t i = 0; i < d.names.size(); ++i) {
        const std::string file = "parts/" + d.names[i] + ".obj";
        tf::io::writeObj(out.path(file), d.parts.meshes[i], "transformable part '" + d.names[i] + "' in source coordinates");
        files.push_back(file);
        partList.push_back({{"bone", d.names[i]},
                            {"file", file},
                            {"volume", d.refined.labeling.volume(i, d.refined.kept)},
                            {"triangles", d.parts.meshes[i].triangles.size()}});
    }
    tf::io::writePartsVdb(out.path("parts.vdb"), d.parts, d.names,
                          {{"transformable_version", pv.version}, {"scene", ps.scene.name}, {"seed", std::to_string(d.seed)}});
    files.push_back("parts.vdb");
    const json skel = {{"optimized", tf::io::skeletonToJson(d.segmentation.skeleton)},
                       {"target", tf::io::skeletonToJson(ps.prepared.target)},
                       {"embedded", tf::io::skeletonToJson(ps.prepared.embedded)}};
    writeText(out.path("skeleton.json"), skel.dump(2) + "\n");
    files.push_back("skeleton.json");
    std::string csv = "iteration,energy,best,temperature,accepted,candidate\n";
    for (const auto& row : d.segmentation.history)
        csv += std::to_string(row.iteration) + "," + csvNumber(row.energy) + "," + csvNumber(row.best) + "," +
               csvNumber(row.temperature) + "," + (row.accepted ? "1" : "0") + "," + csvNumber(row.candidate) + "\n";
    writeText(out.path("energy.csv"), csv);
    files.push_back("energy.csv");
    return partList;
}

// transformation.glb, source.glb, transformed.glb and target.glb; returns report.json `poses`
// and the bytes the viewer embeds (the animation, the target).
json writeGlbFiles(const OutputFolder& out, const tf::PreparedScene& ps, const tf::RunResult& d, const Provenance& pv,
                   std::vector<std::string>& files, std::string& animationBytes, std::string& targetBytes) {
    const tf::Animation& anim = d.animation;
    std::vector<tf::io::GltfPart> gparts;
    for (size_t i = 0; i < d.names.size(); ++i) {
        tf::io::GltfPart gp;
        gp.name = d.names[i];
        gp.mesh = d.parts.meshes[i];
        gp.pivot = d.tree.parts[i].pivot;
        gp.colour = tf::io::partColour(i);
        gparts.push_back(gp);
    }
    auto readBytes = [](const std::string& path) {
        std::ifstream f(path, std::ios::binary);
        return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    };
    tf::io::writeGlb(out.path("transformation.glb"), gparts, anim.times, anim.poses, pv.gltf);
    files.push_back("transformation.glb");
    animationBytes = readBytes(out.path("transformation.glb"));
    // Static models: the coloured parts in place, and the transformed model.
    tf::io::writeGlb(out.path("source.glb"), gparts, {}, {}, pv.gltf);
    std::vector<tf::io::GltfPart> moved = gparts;
    for (size_t i = 0; i < moved.size(); ++i) {
        const tf::RigidTransform& t = d.refined.transforms[i];
        moved[i].mesh.transform(tf::Affine{{{{t.rotation[0][0], t.rotation[1][0], t.rotation[2][0]},
                                             {t.rotation[0][1], t.rotation[1][1], t.rotation[2][1]},
                                             {t.rotation[0][2], t.rotation[1][2], t.rotation[2][2]}}},
                                           t.translation});
        moved[i].pivot = t.apply(moved[i].pivot);
    }
    tf::io::writeGlb(out.path("transformed.glb"), moved, {}, {}, pv.gltf);
    files.push_back("source.glb");
    files.push_back("transformed.glb");
    // The prepared target model (scaled, turned and aligned like the skeleton), in the frame
    // of transformed.glb: to judge the design against, and the viewer's ghost.
    if (ps.inputs.hasTargetModel) {
        tf::io::GltfPart tp;
        tp.name = "target";
        tp.mesh = ps.prepared.targetModel;
        tp.colour = {{0.7f, 0.7f, 0.7f, 1.0f}};
        tf::io::writeGlb(out.path("target.glb"), {tp}, {}, {}, pv.gltf);
        files.push_back("target.glb");
        targetBytes = readBytes(out.path("target.glb"));
    }
    // Each node's TRS at the start and the end of the clip, for scripts that check a player.
    json poseSource = json::object(), poseTransformed = json::object();
    const glm::dmat3 C = tf::io::sourceToGltfMatrix(ps.scene.up);
    auto trs = [&C](const tf::RigidTransform& w, const tf::Vec3& pivot) {
        const tf::RigidTransform g = tf::io::inFrame(w, C);
        const glm::dquat q = glm::normalize(glm::quat_cast(g.rotation));
        return json{{"translation", vec(g.apply(C * pivot))}, {"rotation", {q.x, q.y, q.z, q.w}}};
    };
    for (size_t i = 0; i < d.names.size(); ++i) {
        poseSource[d.names[i]] = trs(anim.poses.front()[i], d.tree.parts[i].pivot);
        poseTransformed[d.names[i]] = trs(anim.poses.back()[i], d.tree.parts[i].pivot);
    }
    return {{"frame", "glTF: Y up, metres; node translation and XYZW rotation"},
            {"source", poseSource},
            {"transformed", poseTransformed}};
}

// masks.exr, preview.png, frames.png and viewer.html, by the Embree renderer.
void writePictureFiles(const OutputFolder& out, const tf::PreparedScene& ps, const tf::RunResult& d,
                       const Provenance& pv, const std::string& animationBytes, const std::string& targetBytes,
                       bool quiet, std::vector<std::string>& files) {
    const tf::Animation& anim = d.animation;
    PosedParts posed;
    posed.names = d.names;
    for (size_t i = 0; i < d.names.size(); ++i) {
        const auto c = tf::io::partColour(i);
        posed.parts.meshes.push_back(d.parts.meshes[i]);
        posed.parts.colours.push_back({{c[0], c[1], c[2]}});
        posed.pivots.push_back(d.tree.parts[i].pivot);
    }
    posed.times = anim.times;
    posed.poses = anim.poses;
    posed.up = ps.scene.up;
    writeMasks(out.path("masks.exr"), posed, "transformed", 640, 480, 9, pv.image);
    files.push_back("masks.exr");
    tf::io::writePng(out.path("preview.png"),
                     tf::previewPicture(posed.parts, anim.poses.back(),
                                        ps.inputs.hasTargetModel ? &ps.prepared.targetModel : nullptr,
                                        tf::picturesOptionsFor(ps.scene.up)),
                     pv.image);
    files.push_back("preview.png");
    tf::PicturesOptions sheet = tf::picturesOptionsFor(ps.scene.up);
    sheet.panelWidth = sheet.panelHeight = 300;
    sheet.samplesPerAxis = 2;
    tf::io::writePng(out.path("frames.png"), tf::framesPicture(posed.parts, anim.times, anim.poses, posed.pivots, sheet),
                     pv.image);
    files.push_back("frames.png");
    if (tf::io::viewerAvailable()) {
        tf::io::writeViewerHtml(out.path("viewer.html"), animationBytes, ps.scene.name + ": transformable", targetBytes);
        files.push_back("viewer.html");
    } else if (!quiet) {
        std::cerr << "transformable: note: built without node and npm, so no viewer.html" << std::endl;
    }
}

// report.json `planning`.
json planningJson(const tf::PreparedScene& ps, const tf::RunResult& d) {
    const tf::Animation& anim = d.animation;
    const tf::KinematicTree& tree = d.tree;
    const std::vector<std::string>& names = d.names;
    json order = json::array(), segments = json::array();
    for (int g : anim.level1.order) order.push_back(tree.groups[size_t(g)].name);
    for (const auto& gm : anim.groups) {
        json allowed = json::array();
        for (const auto& c : gm.allowedContacts)
            allowed.push_back({{"parts", {names[size_t(c.a)], names[size_t(c.b)]}}, {"reason", c.reason()}});
        segments.push_back({{"group", gm.part >= 0 ? gm.name + ":" + names[size_t(gm.part)] : gm.name},
                            {"status", tf::toString(gm.status)},
                            {"start", gm.start},
                            {"end", gm.end},
                            {"iterations", gm.iterations},
                            {"collision_checks", gm.checks},
                            {"tree_nodes", gm.nodes},
                            {"waypoints", gm.waypoints},
                            {"seconds", gm.seconds},
                            {"attempts", gm.attempts},
                            {"replans", gm.replans},
                            {"allowed_contacts", allowed}});
    }
    json deferred = json::array(), split = json::array();
    for (int g : anim.deferred) deferred.push_back(tree.groups[size_t(g)].name);
    for (int g : anim.split) split.push_back(tree.groups[size_t(g)].name);
    json planning = {{"groups", tree.groups.size()},
                     {"order", order},
                     {"deferred", deferred},
                     {"split", split},
                     {"tree_nodes", anim.level1.nodes},
                     {"tree_edges", anim.level1.edges},
                     {"level1_cost", anim.level1.pathCost},
                     {"level1_seconds", anim.level1Seconds},
                     {"level2_seconds", anim.level2Seconds},
                     {"duration", anim.times.back()},
                     {"time_limit_reached", anim.timeLimitReached},
                     {"attempts", attemptsJson(anim)},
                     {"keyframes", anim.times.size()},
                     {"segments", segments},
                     {"seconds", d.planSeconds}};
    // The paper's own figure for this scene, when it is one of the paper's (PaperFigures.h).
    if (const tf::PaperTable1Row* paper = tf::paperTable1(ps.scene.name)) planning["paper_level2_seconds"] = paper->level2Seconds;
    return planning;
}

// report.json `inputs`.
json inputsJson(const tf::PreparedScene& ps) {
    const tf::Scene& scene = ps.scene;
    const tf::VoxelizeResult& source = ps.source;
    const tf::MeshDiagnostics& sd = source.diagnostics;
    json inputs = {{"source", {{"file", scene.source},
                               {"vertices", sd.vertices},
                               {"triangles", sd.triangles},
                               {"closed", sd.closed},
                               {"shells", sd.shells},
                               {"inside_test", tf::toString(source.solid.insideTest)},
                               {"volume", source.solid.volume()}}},
                   {"target", {{"skeleton", scene.target.skeleton},
                               {"format", ps.inputs.targetFormat},
                               {"bones", ps.prepared.target.realBoneCount()},
                               {"virtual_bones", ps.prepared.target.virtualBoneCount()},
                               {"model", scene.target.model}}},
                   {"scale", ps.prepared.scale},
                   {"ds", ps.prepared.ds},
                   {"resolution", scene.resolution},
                   {"voxel_size", source.solid.lattice.h},
                   {"lattice_origin", {source.solid.lattice.origin.x, source.solid.lattice.origin.y, source.solid.lattice.origin.z}},
                   {"voxels", source.solid.size()}};
    inputs["source"]["fidelity"] = fidelityJson(ps.sourceFidelity);
    if (ps.search.ran()) inputs["resolution_search"] = searchJson(ps.search, scene.resolutionAuto);
    if (ps.inputs.hasTargetModel) {
        inputs["target"]["model_vertices"] = ps.target.diagnostics.vertices;
        inputs["target"]["model_inside_test"] = tf::toString(ps.target.solid.insideTest);
        inputs["target"]["fidelity"] = fidelityJson(ps.targetFidelity);
    }
    return inputs;
}

// report.json `quality`.
json qualityJson(const tf::DesignQuality& q) {
    return {{"end_pose_overlap_fraction", q.endPoseOverlapFraction},
            {"target_precision", q.targetPrecision},
            {"target_recall", q.targetRecall},
            {"target_iou", q.targetIou},
            {"silhouette_iou", {{"front", q.silhouette.front}, {"side", q.silhouette.side}, {"top", q.silhouette.top}}},
            {"parts_volume_fraction", q.partsVolumeFraction},
            {"source_surface_kept", q.sourceSurfaceKept},
            {"largest_part_fraction", q.largestPartFraction},
            {"components_per_part", q.maxComponents},
            {"components", q.componentsPerPart},
            {"self_collision_fraction", q.endPoseOverlapFraction * q.partsVolumeFraction}};
}

// report.json `designs`: every design runDesign tried, and `restarts` with --restarts.
void addDesignTries(json& report, const tf::RunResult& d, uint64_t firstSeed, int restarts) {
    json tries = json::array(), scores = json::array();
    for (const tf::DesignTry& t : d.tries) {
        json j = {{"seed", t.seed}, {"score", t.score}, {"redesign", t.redesign}, {"kept", t.kept}};
        if (t.planned) j["colliding_samples"] = t.collidingSamples;
        tries.push_back(j);
        if (!t.redesign) scores.push_back({{"seed", t.seed}, {"score", t.score}});
    }
    report["designs"] = tries;
    if (restarts > 1)
        report["restarts"] = {{"count", restarts}, {"first_seed", firstSeed}, {"chosen_seed", d.seed}, {"scores", scores}};
}

// What report.json records besides the scene and the design.
struct RunOutputs {
    int argc;
    char** argv;
    tf::SegmentMethod method;
    unsigned without;
    int threadCap;
    uint64_t firstSeed;
    int restarts;
    bool plan;
    const json& parts;
    const json& planning;
    const json& check;
    const json& poses;
};

// report.json, all but `timings` and `files`.
json reportJson(const tf::Scene& scene, const tf::PreparedScene& ps, const tf::RunResult& d, const RunOutputs& o) {
    const tf::SegmentResult& r = d.segmentation;
    json report;
    json command = json::array();
    for (int i = 0; i < o.argc; ++i) command.push_back(o.argv[i]);
    report["transformable"] = {{"version", TRANSFORMABLE_VERSION}, {"git_commit", TRANSFORMABLE_GIT_COMMIT},
                               {"command", command}};
    report["scene"] = tf::io::sceneToJson(scene);
    report["inputs"] = inputsJson(ps);
    report["options"] = {{"method", tf::toString(o.method)},
                         {"seed", scene.annealing.seed},
                         {"iterations", scene.annealing.maxIterations},
                         {"resolution", scene.resolution},
                         {"volume", tf::toString(scene.volume)},
                         {"sites", tf::toString(scene.sites)},
                         {"without", tf::termsToString(o.without)},
                         {"threads", o.threadCap},  // the cap applied; 0: all cores
                         {"kerf", scene.kerfVoxels}};
    report["objective"] = {{"Q1", r.terms.q1}, {"Q2", r.terms.q2}, {"Q3", r.terms.q3},
                           {"Q4", r.terms.q4}, {"Q5", r.terms.q5}, {"Q6", r.terms.q6}, {"Q7", r.terms.q7}, {"total", r.terms.total()}};
    report["segmentation"] = {{"method", tf::toString(o.method)},
                              {"volume", tf::toString(scene.volume)},
                              {"parts", r.bones.size()},
                              {"iterations", r.iterations},
                              {"status", tf::toString(r.status)},
                              {"seconds", r.seconds},
                              {"seconds_per_iteration", r.secondsPerIteration},
                              {"initial_energy", r.initialEnergy}};
    if (const tf::PaperTable1Row* paper = tf::paperTable1(scene.name))
        report["segmentation"]["paper_seconds_per_iteration"] = paper->secondsPerIteration;
    report["quality"] = qualityJson(d.quality);
    addDesignTries(report, d, o.firstSeed, o.restarts);
    const tf::RefineResult& refined = d.refined;
    report["refinement"] = {{"method", tf::toString(scene.refine)},
                            {"hollow_voxels", tf::refineOptionsFor(scene.refine, scene.hollowVoxels).hollowVoxels},
                            {"energy_start", refined.energyStart},
                            {"energy_end", refined.energyEnd},
                            {"sweeps", refined.sweeps},
                            {"changed_voxels", refined.changed},
                            {"left_out_voxels", refined.leftOut},
                            {"reattached_voxels", refined.reattached},
                            {"seconds", refined.seconds}};
    report["parts"] = o.parts;
    if (o.plan) {
        report["planning"] = o.planning;
        report["check"] = o.check;
        report["poses"] = o.poses;
    }
    return report;
}

}  // namespace

int runSegment(const SegmentArgs& a, int argc, char** argv, bool plan) {
    using clock = std::chrono::steady_clock;
    const auto t0 = clock::now();
    auto since = [](clock::time_point t) { return std::chrono::duration<double>(clock::now() - t).count(); };
    tf::Scene scene = sceneFromArgs(a);
    const tf::SegmentMethod method = tf::parseSegmentMethod(a.method);
    const unsigned without = tf::parseTerms(a.without, "--without");
    // --threads (or a manifest's "threads"), else SLURM_CPUS_PER_TASK, else all cores (0).
    const int threadCap = a.threads > 0 ? a.threads : threadsFromEnvironment();
    std::unique_ptr<tbb::global_control> threads;
    if (threadCap > 0)
        threads = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, size_t(threadCap));
    OutputFolder out(a.out, a.force, {a.scene, scene.source, scene.target.skeleton, scene.target.model});

    tf::PrepareSceneOptions pso;
    if (!a.maxMemory.empty()) pso.maxMemoryBytes = parseBytes(a.maxMemory, "--max-memory");
    const tf::PreparedScene ps = tf::prepareScene(scene, pso);  // bad input fails here, before any output
    scene.resolution = ps.scene.resolution;                      // the one chosen, with --resolution auto
    printPrepared(ps, a.quiet);
    out.open();

    ProgressLine progress(a.quiet);
    tf::RunOptions ro;
    ro.method = method;
    ro.terms = tf::AllTerms & ~without;
    ro.restarts = std::max(1, a.restarts);
    ro.plan = plan;
    // --time-limit covers the whole run: annealing gets what loading left, planning the rest.
    ro.timeLimitSeconds = a.timeLimit > 0.0 ? std::max(1e-3, a.timeLimit - since(t0)) : 0.0;
    ro.progress = [&progress](const tf::SegmentProgress& p) { return progress.segment(p); };
    ro.cancelled = [] { return gInterrupted.load(); };
    ro.log = [&progress](const std::string& line) { progress.line(line); };
    const uint64_t firstSeed = scene.annealing.seed;
    const tf::RunResult d = tf::runDesign(ps, ro);
    if (d.status == tf::RunStatus::Cancelled || gInterrupted) {
        progress.line("");
        std::cerr << "transformable: interrupted; nothing written" << std::endl;
        return 130;
    }
    scene.annealing.seed = d.seed;  // the design kept: the report's scene reproduces it

    const auto t3 = clock::now();
    const Provenance pv = provenanceOf(scene, method);
    std::vector<std::string> files;
    const json partList = writeDesignFiles(out, ps, d, pv, files);
    const double extractSeconds = d.extractSeconds + since(t3);

    json planning, check, poses;
    double picturesSeconds = 0.0;
    if (plan) {
        std::string animationBytes, targetBytes;
        poses = writeGlbFiles(out, ps, d, pv, files, animationBytes, targetBytes);
        const auto t5 = clock::now();
        writePictureFiles(out, ps, d, pv, animationBytes, targetBytes, a.quiet, files);
        picturesSeconds = since(t5);
        planning = planningJson(ps, d);
        // Checked by voxel probes on the animation as a glTF player samples it (decision 13):
        // animate's own check of the animation it kept.
        const tf::CheckResult& c = d.animation.check;
        check = checkJson(c, d.names, "voxel probes of the part meshes voxelized again, one voxel layer peeled off each part");
        // The end pose measured honestly, with no pair excused (docs/design.md decision 12).
        addEndPose(check, d.endPose);
        if (!a.quiet && !d.endPose.collisionFree())
            std::cerr << "transformable: warning: " << a.out << ": the transformed pose overlaps: "
                      << 100.0 * d.endPose.overlapFraction << " % of the part volume lies inside another part, up to "
                      << d.endPose.maxPenetrationVoxels << " voxels deep (see check)" << std::endl;
        std::ostringstream line;
        line << "plan: order " << planning["order"].dump() << ", level 2 " << d.animation.level2Seconds
             << " s; check: " << checkSummary(c) << " over " << c.framesChecked << " frames";
        progress.line(line.str());
    }

    const tf::SegmentResult& r = d.segmentation;
    RunOutputs outs{argc, argv, method, without, threadCap, firstSeed, ro.restarts, plan, partList, planning, check, poses};
    json report = reportJson(scene, ps, d, outs);
    report["timings"] = {{"load", ps.loadSeconds},    {"prepare", ps.prepareSeconds}, {"voxelize", ps.voxelizeSeconds}, {"fidelity", ps.fidelitySeconds},
                         {"segment", r.seconds},      {"export", extractSeconds},  {"pictures", picturesSeconds},
                         {"total", since(t0)}};
    files.push_back("report.json");
    report["files"] = files;
    writeText(out.path("report.json"), report.dump(2) + "\n");
    out.commit();
    if (plan && !d.collisionFree()) {
        std::cerr << "transformable: error: " << a.out << ": the animation is not collision-free (see check in report.json)" << std::endl;
        return 1;
    }
    if (!a.quiet)
        std::cerr << "segment: " << r.bones.size() << " parts, energy " << r.initialEnergy << " -> " << r.terms.total()
                  << " in " << r.iterations << " iterations (" << tf::toString(r.status) << "), "
                  << r.secondsPerIteration * 1000.0 << " ms per iteration; wrote " << a.out << std::endl;
    return 0;
}

// `check DIR`: re-examines a finished run from its files alone (transformation.glb, the part
// meshes, report.json), with voxel probes, not the planner's Embree test (decision 13).
int runCheck(const std::string& dir, bool quiet) {
    namespace fs = std::filesystem;
    const std::string reportPath = (fs::path(dir) / "report.json").string();
    json report = readJsonFile(reportPath, "no such file (is this the output folder of `transformable run`?)");
    if (!report.contains("planning") || !report.contains("inputs"))
        throw tf::InputError(reportPath, "has no planning section (written by `transformable run`, not `segment`?)");
    const tf::io::GltfAnimation anim = tf::io::readGlbAnimation((fs::path(dir) / "transformation.glb").string());
    const double h = report["inputs"]["voxel_size"].get<double>();
    // Hollow parts are voxelized by crossing parity (CheckAnimation.h), as `run` did.
    const bool hollow = report.contains("refinement") && report["refinement"].value("left_out_voxels", 0) > 0;
    std::vector<tf::TriangleMesh> meshes;
    std::vector<std::string> objs;
    for (const std::string& name : anim.names) {
        objs.push_back((fs::path(dir) / "parts" / (name + ".obj")).string());
        meshes.push_back(tf::io::readMesh(objs.back()).mesh);
    }
    tf::VoxelLattice lattice;
    lattice.h = h;
    // Folders from before lattice_origin: the lattice through the origin (the phase differs).
    if (report["inputs"].contains("lattice_origin")) {
        const json& o = report["inputs"]["lattice_origin"];
        lattice.origin = tf::Vec3(o[0].get<double>(), o[1].get<double>(), o[2].get<double>());
    }
    std::vector<std::pair<double, double>> windows;
    for (const auto& s : report["planning"]["segments"]) windows.push_back({s["start"].get<double>(), s["end"].get<double>()});
    const tf::DesignCheck dc = tf::checkDesign(meshes, lattice, hollow, objs, anim.times, anim.poses, anim.pivots, windows);
    if (!quiet)
        for (int i : dc.parts.thin) std::cerr << "check: note: " << objs[size_t(i)] << " is thinner than a voxel; it is not probed" << std::endl;
    const tf::CheckResult& c = dc.check;
    report["check"] = checkJson(c, anim.names,
                                "voxel probes of the part meshes re-voxelized from parts/*.obj, one voxel layer peeled off "
                                "each part; poses from transformation.glb");
    addEndPose(report["check"], dc.endPose);
    const std::string tmp = reportPath + ".partial";
    writeText(tmp, report.dump(2) + "\n");
    std::error_code ec;
    fs::rename(tmp, reportPath, ec);
    if (ec) throw tf::RuntimeFailure(reportPath, "cannot update: " + ec.message());
    if (!quiet)
        std::cerr << "check: " << checkSummary(c)
                  << " over " << c.framesChecked << " frames" << std::endl;
    return c.collisionFree ? 0 : 1;
}

}  // namespace transformable::cli
