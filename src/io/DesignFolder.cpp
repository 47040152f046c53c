// The output folder of `segment` and `run`, and a finished folder read back for `render`
// and `check` (io/DesignFolder.h).
#include "transformable/io/DesignFolder.h"

#include "../JsonUtil.h"

#include "transformable/Error.h"
#include "transformable/PaperFigures.h"
#include "transformable/Pictures.h"
#include "transformable/Pipeline.h"
#include "transformable/Render.h"
#include "transformable/Version.h"
#include "transformable/io/GltfIO.h"
#include "transformable/io/ImageIO.h"
#include "transformable/io/MeshIO.h"
#include "transformable/io/SceneIO.h"
#include "transformable/io/SkeletonIO.h"
#include "transformable/io/ViewerIO.h"

#include <glm/gtc/quaternion.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <unistd.h>

namespace transformable::io {

namespace tf = transformable;
using nlohmann::json;

OutputFolder::OutputFolder(const std::string& dir, bool force, const std::vector<std::string>& inputs)
    : dir_(dir), force_(force) {
    namespace fs = std::filesystem;
    const fs::path target = fs::weakly_canonical(fs::absolute(fs::path(dir_)));
    for (const std::string& in : inputs) {
        if (in.empty()) continue;
        const fs::path p = fs::weakly_canonical(fs::absolute(fs::path(in)));
        const auto rel = p.lexically_relative(target);
        if (!rel.empty() && *rel.begin() != "..")
            throw InputError(dir_, "the output folder would overwrite the input '" + in + "'");
    }
    if (fs::exists(dir_) && !force_) throw InputError(dir_, "output folder exists (use --force to replace it)");
}

void OutputFolder::open() {
    namespace fs = std::filesystem;
    const fs::path parent = fs::absolute(fs::path(dir_)).parent_path();
    std::error_code ec;
    fs::create_directories(parent, ec);
    tmp_ = (parent / ("." + fs::path(dir_).filename().string() + ".partial-" + std::to_string(::getpid()))).string();
    fs::remove_all(tmp_, ec);
    if (!fs::create_directories(tmp_, ec) || ec) throw RuntimeFailure(dir_, "cannot create the output folder");
}

OutputFolder::~OutputFolder() {
    if (!committed_ && !tmp_.empty()) {
        std::error_code ec;
        std::filesystem::remove_all(tmp_, ec);
    }
}

std::string OutputFolder::path(const std::string& name) const { return (std::filesystem::path(tmp_) / name).string(); }

void OutputFolder::commit() {
    namespace fs = std::filesystem;
    std::error_code ec;
    if (fs::exists(dir_)) fs::remove_all(dir_, ec);
    fs::rename(tmp_, dir_, ec);
    if (ec) throw RuntimeFailure(dir_, "cannot move the results into place: " + ec.message());
    committed_ = true;
}

std::vector<RigidTransform> viewPose(const PosedDesign& d, const std::string& view) {
    if (d.times.empty()) throw InputError("", "the design has no animation");
    if (view == "source") return d.poses.front();
    if (view == "transformed") return d.poses.back();
    if (view.rfind("time=", 0) == 0) {
        char* end = nullptr;
        const std::string num = view.substr(5);
        const double t = std::strtod(num.c_str(), &end);
        if (num.empty() || *end != '\0' || !std::isfinite(t) || t < d.times.front() || t > d.times.back())
            throw InputError("", "--view " + view + ": the time must be a number of seconds in [" +
                                     std::to_string(d.times.front()) + ", " + std::to_string(d.times.back()) + "]");
        return sampleAnimation(d.times, d.poses, d.pivots, t);
    }
    throw InputError("", "--view " + view + ": expected source, transformed or time=T");
}

Image writeMasks(const std::string& path, const PosedDesign& d, const MasksOptions& options,
                 const std::map<std::string, std::string>& metadata) {
    const std::vector<RigidTransform> pose = viewPose(d, options.view);
    const PicturesOptions po = picturesOptionsFor(d.up);
    // Every keyframe's bounds: one camera for all views.
    const Camera cam = frameBox(animationBounds(d.parts, d.poses), options.width, options.height, po.viewDir, 30.0, po.up);
    RenderOptions ro;
    ro.samplesPerAxis = std::max(1, int(std::lround(std::sqrt(double(options.samplesPerPixel)))));
    const RenderResult r = render(posedItems(d.parts, pose), cam, ro);
    std::map<std::string, std::string> meta = metadata;
    meta["transformable/view"] = options.view;
    meta["transformable/samples_per_pixel"] = std::to_string(ro.samplesPerAxis * ro.samplesPerAxis);
    writeMasksExr(path, r, d.names, cam, meta);
    return toImage(r);
}

json fidelityJson(const FidelityResult& f) {
    return {{"max_distance_voxels", f.maxDistanceVoxels},
            {"mean_distance_voxels", f.meanDistanceVoxels},
            {"area_lost_fraction", f.areaLostFraction},
            {"thin_features", f.thinFeatureFraction},
            {"thin_lost_fraction", f.thinLostFraction},
            {"hidden_fraction", f.hiddenFraction},
            {"samples", f.samples},
            {"seconds", f.seconds}};
}

json searchJson(const ResolutionSearch& s, bool automatic) {
    json probes = json::array();
    for (const auto& p : s.probes)
        probes.push_back({{"resolution", p.resolution},
                          {"source_thin_lost_fraction", p.sourceThinLost},
                          {"target_thin_lost_fraction", p.targetThinLost},
                          {"keeps", p.keeps}});
    return {{"automatic", automatic},
            {"threshold", kThinLostThreshold},
            {"keeping_resolution", s.resolution},
            {"largest_fitting", s.largestFitting},
            {"probes", probes}};
}

namespace {

using internal::csvNumber;
using internal::vec;
using internal::readJsonFile;
using internal::writeText;

std::string readBytes(const std::string& path) {
    std::ifstream f(path, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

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
            {"contact_voxels", tf::kCheckSettings.contactVoxels},
            {"method", method},
            {"first_collisions", first}};
}

// The end pose's figures in report.json `check` (docs/design.md decision 12).
void addEndPose(json& check, const tf::PoseOverlap& p) {
    check["end_pose_overlap_fraction"] = p.overlapFraction;
    check["max_penetration_voxels"] = p.maxPenetrationVoxels;
    check["end_pose_overlapping_pairs"] = p.overlappingPairs;
    check["end_pose_inseparable_pairs"] = p.inseparablePairs;
    check["end_pose_collision_free"] = p.collisionFree();
}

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

// parts/*.obj, parts.vdb, skeleton.json, energy.csv and (with a target model) silhouettes.png; returns report.json `parts`.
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
    if (ps.hasTarget()) {  // the silhouettes report.json `quality` scores, as Quality.h projects them
        tf::io::writePng(out.path("silhouettes.png"),
                         tf::silhouettePicture(tf::silhouetteViews(tf::qualityInputFor(ps, d.refined))), pv.image);
        files.push_back("silhouettes.png");
    }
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
                       DesignFolderResult& result) {
    std::vector<std::string>& files = result.files;
    const tf::Animation& anim = d.animation;
    PosedDesign posed;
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
    writeMasks(out.path("masks.exr"), posed, MasksOptions{}, pv.image);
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
    } else {
        result.notes.push_back("built without node and npm, so no viewer.html");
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
                            {"slide", gm.slid},
                            {"parked", gm.parked},
                            {"detached", gm.detached},
                            {"allowed_contacts", allowed}});
    }
    json deferred = json::array(), split = json::array(), detached = json::array();
    for (const auto& gm : anim.groups)
        if (gm.detached) detached.push_back(names[size_t(gm.part >= 0 ? gm.part : tree.groups[size_t(gm.group)].parts.front())]);
    for (int g : anim.deferred) deferred.push_back(tree.groups[size_t(g)].name);
    for (int g : anim.split) split.push_back(tree.groups[size_t(g)].name);
    json planning = {{"groups", tree.groups.size()},
                     {"order", order},
                     {"deferred", deferred},
                     {"split", split},
                     {"detached", detached},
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
            {"assemblable", q.assemblable()},
            {"locked_groups", q.lockedGroups},
            {"locked_at_rest", q.lockedAtRest},
            {"self_collision_fraction", q.endPoseOverlapFraction * q.partsVolumeFraction}};
}

// report.json `designs`: every design runDesign tried, and `restarts` with --restarts.
void addDesignTries(json& report, const tf::RunResult& d, uint64_t firstSeed, int restarts) {
    json tries = json::array(), scores = json::array();
    for (const tf::DesignTry& t : d.tries) {
        json j = {{"seed", t.seed}, {"placement_variant", t.variant}, {"score", t.score}, {"redesign", t.redesign},
                  {"kept", t.kept}};
        if (t.planned) j["colliding_samples"] = t.collidingSamples;
        j["locked_groups"] = t.lockedGroups;
        j["locked_at_rest"] = t.lockedAtRest;
        tries.push_back(j);
        if (!t.redesign) scores.push_back({{"seed", t.seed}, {"score", t.score}});
    }
    report["designs"] = tries;
    if (restarts > 1)
        report["restarts"] = {{"count", restarts}, {"first_seed", firstSeed}, {"chosen_seed", d.seed}, {"scores", scores}};
}

// report.json `target_scale`, with target.scale "fit": every size tried, its design's score and
// whether that design can be put together; the chosen one is the scene's target.scale (and
// the variant the search went on to, the scene's placement_variant).
void addScaleSearch(json& report, const tf::Scene& scene, const std::vector<std::pair<double, double>>& tried,
                    const std::vector<bool>& assemblable) {
    if (tried.empty()) return;
    json list = json::array();
    for (size_t i = 0; i < tried.size(); ++i) {
        json t = {{"scale", tried[i].first}, {"score", tried[i].second}};
        if (i < assemblable.size()) t["assemblable"] = bool(assemblable[i]);
        list.push_back(t);
    }
    report["target_scale"] = {{"fit", true}, {"chosen", scene.target.scale}, {"tried", list}};
}

// report.json, all but `timings` and `files`.
json reportJson(const tf::Scene& scene, const tf::PreparedScene& ps, const tf::RunResult& d, const DesignFolderOptions& o) {
    const tf::SegmentResult& r = d.segmentation;
    json report;
    report["transformable"] = {{"version", TRANSFORMABLE_VERSION}, {"git_commit", TRANSFORMABLE_GIT_COMMIT},
                               {"command", o.command}};
    report["scene"] = tf::io::sceneToJson(scene);
    report["inputs"] = inputsJson(ps);
    report["options"] = {{"method", tf::toString(o.method)},
                         {"seed", scene.annealing.seed},
                         {"iterations", scene.annealing.maxIterations},
                         {"resolution", scene.resolution},
                         {"volume", tf::toString(scene.volume)},
                         {"sites", tf::toString(scene.sites)},
                         {"without", tf::termsToString(o.without)},
                         {"threads", o.threads},  // the cap applied; 0: all cores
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
    addScaleSearch(report, scene, o.scalesTried, o.scalesAssemblable);
    const tf::RefineResult& refined = d.refined;
    const tf::RefineOptions refineOptions = tf::refineOptionsFor(scene);  // as runDesign refined
    report["refinement"] = {{"method", tf::toString(scene.refine)},
                            {"hollow_voxels", refineOptions.hollowVoxels},
                            {"confine_cost", refineOptions.confineCost},
                            {"region_thickness", refineOptions.regionThickness},
                            {"energy_start", refined.energyStart},
                            {"energy_end", refined.energyEnd},
                            {"sweeps", refined.sweeps},
                            {"changed_voxels", refined.changed},
                            {"left_out_voxels", refined.leftOut},
                            {"cleared_voxels", refined.cleared},
                            {"reattached_voxels", refined.reattached},
                            {"seconds", refined.seconds}};
    return report;
}

}  // namespace

DesignFolderResult writeDesignFolder(OutputFolder& out, const PreparedScene& ps, const RunResult& d,
                                     const DesignFolderOptions& o) {
    using clock = std::chrono::steady_clock;
    auto since = [](clock::time_point t) { return std::chrono::duration<double>(clock::now() - t).count(); };
    Scene scene = ps.scene;
    scene.annealing.seed = d.seed;  // the design kept: the report's scene reproduces it
    scene.placementVariant = d.placementVariant;
    DesignFolderResult result;
    const auto t0 = clock::now();
    const Provenance pv = provenanceOf(scene, o.method);
    const json partList = writeDesignFiles(out, ps, d, pv, result.files);
    result.exportSeconds = d.extractSeconds + since(t0);
    json report = reportJson(scene, ps, d, o);
    report["parts"] = partList;
    if (o.plan) {
        std::string animationBytes, targetBytes;
        report["poses"] = writeGlbFiles(out, ps, d, pv, result.files, animationBytes, targetBytes);
        const auto t1 = clock::now();
        writePictureFiles(out, ps, d, pv, animationBytes, targetBytes, result);
        result.picturesSeconds = since(t1);
        report["planning"] = planningJson(ps, d);
        // Checked by voxel probes on the animation as a glTF player samples it (decision 13):
        // animate's own check of the animation it kept; the end pose with no pair excused
        // (decision 12).
        json check = checkJson(d.animation.check, d.names,
                               "the part meshes voxelized again; a pair collides when its voxels overlap and no shift of "
                               "one voxel takes them apart");
        addEndPose(check, d.endPose);
        report["check"] = check;
    }
    report["timings"] = {{"load", ps.loadSeconds},
                         {"prepare", ps.prepareSeconds},
                         {"voxelize", ps.voxelizeSeconds},
                         {"fidelity", ps.fidelitySeconds},
                         {"segment", d.segmentation.seconds},
                         {"export", result.exportSeconds},
                         {"pictures", result.picturesSeconds},
                         {"total", since(o.started)}};
    result.files.push_back("report.json");
    report["files"] = result.files;
    writeText(out.path("report.json"), report.dump(2) + "\n");
    result.report = std::move(report);
    return result;
}

namespace {

const char* kNotARunFolder = "no such file (is this the output folder of `transformable run`?)";

std::vector<TriangleMesh> readPartMeshes(const std::string& dir, const std::vector<std::string>& names,
                                         std::vector<std::string>& files) {
    std::vector<TriangleMesh> meshes;
    for (const std::string& name : names) {
        files.push_back((std::filesystem::path(dir) / "parts" / (name + ".obj")).string());
        meshes.push_back(readMesh(files.back()).mesh);
    }
    return meshes;
}

}  // namespace

DesignFolder readDesignFolder(const std::string& dir) {
    namespace fs = std::filesystem;
    DesignFolder f;
    f.report = readJsonFile((fs::path(dir) / "report.json").string(), kNotARunFolder);
    const json& report = f.report;
    const GltfAnimation anim = readGlbAnimation((fs::path(dir) / "transformation.glb").string());
    PosedDesign& d = f.design;
    if (report.contains("scene") && report["scene"].contains("up") && report["scene"]["up"].is_string())
        d.up = report["scene"]["up"].get<std::string>();
    d.names = anim.names;
    d.pivots = anim.pivots;
    d.times = anim.times;
    d.poses = anim.poses;
    std::vector<std::string> files;
    d.parts.meshes = readPartMeshes(dir, anim.names, files);
    for (size_t i = 0; i < anim.names.size(); ++i) {
        const auto c = partColour(i);
        d.parts.colours.push_back({{c[0], c[1], c[2]}});
    }
    std::map<std::string, std::string>& meta = f.metadata;
    if (report.contains("transformable")) {
        const json& t = report["transformable"];
        meta["transformable/version"] = t.value("version", "") + "+" + t.value("git_commit", "");
    }
    if (report.contains("options")) {
        meta["transformable/options"] = report["options"].dump();
        if (report["options"].contains("seed")) meta["transformable/seed"] = report["options"]["seed"].dump();
    }
    if (report.contains("scene") && report["scene"].contains("name") && report["scene"]["name"].is_string())
        meta["transformable/scene"] = report["scene"]["name"].get<std::string>();
    return f;
}

FolderCheck checkDesignFolder(const std::string& dir) {
    namespace fs = std::filesystem;
    const std::string reportPath = (fs::path(dir) / "report.json").string();
    json report = readJsonFile(reportPath, kNotARunFolder);
    if (!report.contains("planning") || !report.contains("inputs"))
        throw InputError(reportPath, "has no planning section (written by `transformable run`, not `segment`?)");
    const GltfAnimation anim = readGlbAnimation((fs::path(dir) / "transformation.glb").string());
    const double h = report["inputs"]["voxel_size"].get<double>();
    // Hollow parts are voxelized by crossing parity (CheckAnimation.h), as `run` did.
    const bool hollow = report.contains("refinement") && report["refinement"].value("left_out_voxels", 0) > 0;
    std::vector<std::string> objs;
    const std::vector<TriangleMesh> meshes = readPartMeshes(dir, anim.names, objs);
    VoxelLattice lattice;
    lattice.h = h;
    // Folders from before lattice_origin: the lattice through the origin (the phase differs).
    if (report["inputs"].contains("lattice_origin")) {
        const json& o = report["inputs"]["lattice_origin"];
        lattice.origin = Vec3(o[0].get<double>(), o[1].get<double>(), o[2].get<double>());
    }
    std::vector<std::pair<double, double>> windows;
    for (const auto& s : report["planning"]["segments"]) windows.push_back({s["start"].get<double>(), s["end"].get<double>()});
    const DesignCheck dc = checkDesign(meshes, lattice, hollow, objs, anim.times, anim.poses, anim.pivots, windows);
    FolderCheck result;
    result.check = dc.check;
    result.endPose = dc.endPose;
    for (int i : dc.parts.thin) result.thin.push_back(objs[size_t(i)]);
    report["check"] = checkJson(dc.check, anim.names,
                                "the part meshes re-voxelized from parts/*.obj; a pair collides when its voxels overlap and "
                                "no shift of one voxel takes them apart; poses from transformation.glb");
    addEndPose(report["check"], dc.endPose);
    const std::string tmp = reportPath + ".partial";
    writeText(tmp, report.dump(2) + "\n");
    std::error_code ec;
    fs::rename(tmp, reportPath, ec);
    if (ec) throw RuntimeFailure(reportPath, "cannot update: " + ec.message());
    return result;
}

}  // namespace transformable::io
