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
    check["end_pose_collision_free"] = p.maxPenetrationVoxels <= 1.0;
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

}  // namespace

int runSegment(const SegmentArgs& a, int argc, char** argv, bool plan) {
    using clock = std::chrono::steady_clock;
    const auto t0 = clock::now();
    auto since = [](clock::time_point t) { return std::chrono::duration<double>(clock::now() - t).count(); };
    tf::Scene scene = tf::io::readScene(a.scene);
    if (a.seed >= 0) scene.annealing.seed = uint64_t(a.seed);
    if (a.iterations > 0) scene.annealing.maxIterations = a.iterations;
    if (a.resolution > 0 || a.resolutionAuto) {
        scene.resolution = a.resolution > 0 ? a.resolution : scene.resolution;
        scene.resolutionAuto = a.resolutionAuto;
        scene.voxelSize = 0.0;
    }
    // The flags' names were checked by CLI11 (or the manifest reader); parsed once here.
    if (!a.volume.empty()) scene.volume = tf::parseVolumeMode(a.volume);
    if (!a.sites.empty()) scene.sites = tf::parseSiteKind(a.sites);
    if (!a.refine.empty()) scene.refine = tf::parseRefinePreset(a.refine);
    if (!a.weights.empty()) scene.weightProfile = tf::parseWeightProfile(a.weights);
    const tf::SegmentMethod method = tf::parseSegmentMethod(a.method);
    if (a.hollow >= -1.0) scene.hollowVoxels = a.hollow;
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
    const tf::io::SceneInputs& in = ps.inputs;
    const tf::PrepareResult& prep = ps.prepared;
    const tf::VoxelizeResult& source = ps.source;
    const tf::VoxelizeResult& target = ps.target;
    const tf::SegmentInput si = ps.segmentInput();
    tf::SegmentOptions so;
    so.objective.weights = tf::effectiveWeights(scene);
    so.objective.up = scene.up == "z" ? tf::Vec3(0, 0, 1) : tf::Vec3(0, 1, 0);
    so.objective.volume = scene.volume;
    so.objective.terms = tf::AllTerms & ~without;
    so.objective.sites = scene.sites;
    so.method = method;
    so.maxIterations = scene.annealing.maxIterations;
    so.energyThreshold = scene.annealing.energyThreshold;
    so.seed = scene.annealing.seed;
    so.moveRadius = scene.annealing.moveRadius;
    // --time-limit covers the whole run: annealing gets what loading left, planning the rest.
    auto remaining = [&] { return std::max(1e-3, a.timeLimit - since(t0)); };
    so.timeLimitSeconds = a.timeLimit > 0.0 ? remaining() : 0.0;
    double lastPrint = -1.0;
    so.progress = [&](const tf::SegmentProgress& p) {
        if (!a.quiet && (p.seconds - lastPrint >= 0.25 || p.iteration == p.maxIterations)) {
            lastPrint = p.seconds;
            const double eta = p.seconds / double(p.iteration) * double(p.maxIterations - p.iteration);
            std::fprintf(stderr, "\rsegment: iteration %lld/%lld  energy %.4f  best %.4f  temperature %.3f  ETA %.0f s   ",
                         p.iteration, p.maxIterations, p.energy, p.best, p.temperature, eta);
            std::fflush(stderr);
        }
        return !gInterrupted.load();
    };
    // The second level: per-voxel labels, hollow parts (Refine.h). Everything below takes
    // part shape from its result.
    const tf::RefineOptions ro = tf::refineOptionsFor(scene.refine, scene.hollowVoxels);
    tf::QualityInput qi;
    qi.source = &source.solid;
    qi.target = si.target;
    qi.leftRight = prep.plane.normal;
    qi.up = scene.up == "z" ? tf::Vec3(0, 0, 1) : tf::Vec3(0, 1, 0);
    // --restarts N: N seeds from the scene's, each segmented and refined; the design that
    // scores best (mean of the front and side silhouette IoU, less twice the end-pose overlap;
    // without a target, the least overlap) is kept, the first on ties.
    const int restarts = std::max(1, a.restarts);
    const uint64_t firstSeed = scene.annealing.seed;
    tf::SegmentResult r;
    tf::RefineResult refined;
    tf::DesignQuality quality;
    json restartScores = json::array();
    double bestScore = -std::numeric_limits<double>::infinity();
    for (int k = 0; k < restarts; ++k) {
        so.seed = firstSeed + uint64_t(k);
        tf::SegmentResult rk = tf::segment(si, so);
        if (!a.quiet && so.method == tf::SegmentMethod::Annealing) std::fprintf(stderr, "\n");
        if (rk.status == tf::SegmentStatus::Cancelled) {
            std::cerr << "transformable: interrupted; nothing written" << std::endl;
            return 130;
        }
        tf::RefineResult fk = tf::refineScene(ps, rk, ro);
        qi.kept = &fk.kept;
        qi.labeling = &fk.labeling;
        qi.transforms = fk.transforms;
        const tf::DesignQuality qk = tf::measureDesign(qi);
        const double score = si.target ? 0.5 * (qk.silhouette.front + qk.silhouette.side) - 2.0 * qk.endPoseOverlapFraction
                                       : -qk.endPoseOverlapFraction;
        restartScores.push_back({{"seed", so.seed}, {"score", score}});
        if (score > bestScore) {
            bestScore = score;
            r = std::move(rk);
            refined = std::move(fk);
            quality = qk;
            scene.annealing.seed = so.seed;
        }
    }
    so.seed = scene.annealing.seed;
    const tf::Solid& kept = refined.kept;
    const tf::Labeling& labeling = refined.labeling;
    if (!a.quiet && ro.method != tf::RefineMethod::None)
        std::cerr << "refine: energy " << refined.energyStart << " -> " << refined.energyEnd << " in " << refined.sweeps
                  << " sweeps, " << refined.changed << " voxels changed, " << refined.leftOut << " left out, "
                  << refined.seconds << " s" << std::endl;

    // Outputs.
    const auto t3 = clock::now();
    // Voronoi labels keep their exact bisector cuts; refined labels and the naive method's
    // blocks are cut along their label masks.
    tf::ObjectiveOptions siteOptions = so.objective;
    siteOptions.terms = 0;  // only the sites are wanted: no term's tables built
    tf::Objective sitesOf(source.solid, si.target, prep.target, prep.plane, prep.ds, siteOptions);
    const std::vector<tf::Site> voronoiSites = sitesOf.sites(r.skeleton);
    const bool voronoi = ro.method == tf::RefineMethod::None && so.method == tf::SegmentMethod::Annealing;
    const tf::PartExtraction parts =
        tf::extractParts(kept, labeling, voronoi ? &voronoiSites : nullptr, tf::ExtractOptions{scene.kerfVoxels, 3});
    std::filesystem::create_directories(out.path("parts"));
    std::vector<std::string> names, files;
    json partList = json::array();
    for (size_t i = 0; i < r.bones.size(); ++i) {
        const std::string& bone = r.skeleton.bones[size_t(r.bones[i])].name;
        names.push_back(bone);
        const std::string file = "parts/" + bone + ".obj";
        tf::io::writeObj(out.path(file), parts.meshes[i], "transformable part '" + bone + "' in source coordinates");
        files.push_back(file);
        partList.push_back({{"bone", bone},
                            {"file", file},
                            {"volume", labeling.volume(i, kept)},
                            {"triangles", parts.meshes[i].triangles.size()}});
    }
    const std::string version = std::string(TRANSFORMABLE_VERSION) + "+" + TRANSFORMABLE_GIT_COMMIT;
    tf::io::writePartsVdb(out.path("parts.vdb"), parts, names,
                          {{"transformable_version", version},
                           {"scene", scene.name},
                           {"seed", std::to_string(scene.annealing.seed)}});
    files.push_back("parts.vdb");
    json skel = {{"optimized", tf::io::skeletonToJson(r.skeleton)}, {"target", tf::io::skeletonToJson(prep.target)},
                 {"embedded", tf::io::skeletonToJson(prep.embedded)}};
    writeText(out.path("skeleton.json"), skel.dump(2) + "\n");
    files.push_back("skeleton.json");
    std::string csv = "iteration,energy,best,temperature,accepted,candidate\n";
    for (const auto& row : r.history)
        csv += std::to_string(row.iteration) + "," + csvNumber(row.energy) + "," + csvNumber(row.best) + "," +
               csvNumber(row.temperature) + "," + (row.accepted ? "1" : "0") + "," + csvNumber(row.candidate) + "\n";
    writeText(out.path("energy.csv"), csv);
    files.push_back("energy.csv");
    const double extractSeconds = since(t3);

    json planning, check, poses;
    double picturesSeconds = 0.0;
    bool collisionFree = true;
    if (plan) {
        const auto t4 = clock::now();
        const tf::KinematicTree tree = tf::buildKinematics(r.skeleton, r.bones, refined.transforms);
        // The planner plans with the check's own test on the exported part meshes (decision 12).
        const tf::CheckSolids checkParts = tf::voxelizeParts(parts.meshes, source.solid.lattice, refined.leftOut > 0, names);
        if (!a.quiet)
            for (int i : checkParts.thin) std::cerr << "check: note: part " << names[size_t(i)] << " is thinner than a voxel; it is not probed" << std::endl;
        const auto checker = tf::makeCheckChecker(checkParts.solids);
        tf::AnimateOptions ao = tf::animateOptionsFor(ps, scene.annealing.seed);
        ao.planner.cancelled = [] { return gInterrupted.load(); };
        if (a.timeLimit > 0.0) ao.timeLimitSeconds = remaining();
        if (!a.quiet) std::cerr << "plan: " << tree.groups.size() << " joint groups" << std::endl;
        const tf::Animation anim = tf::animate(tree, *checker, kept, labeling, ao);
        if (anim.cancelled || gInterrupted) {
            std::cerr << "transformable: interrupted; nothing written" << std::endl;
            return 130;
        }
        if (!a.quiet && anim.attempts.size() > 1)
            std::cerr << "plan: " << anim.attempts.size() << " attempts (colliding samples "
                      << anim.attempts.front().collidingSamples << " in the first), kept attempt " << anim.kept + 1
                      << " with " << anim.attempts[size_t(anim.kept)].collidingSamples << std::endl;
        std::vector<tf::io::GltfPart> gparts;
        std::vector<tf::Vec3> pivots;
        for (size_t i = 0; i < r.bones.size(); ++i) {
            tf::io::GltfPart gp;
            gp.name = names[i];
            gp.mesh = parts.meshes[i];
            gp.pivot = tree.parts[i].pivot;
            gp.colour = tf::io::partColour(i);
            gparts.push_back(gp);
            pivots.push_back(gp.pivot);
        }
        const json provenance = {{"generator", "transformable " + version},
                             {"scene", scene.name},
                             {"seed", scene.annealing.seed},
                             {"resolution", scene.resolution},
                             {"volume", tf::toString(scene.volume)},
                             {"method", tf::toString(method)}};
        json extras = provenance;
        if (scene.up != "y") extras["source_to_gltf"] = tf::io::sourceToGltf(scene.up);
        tf::io::writeGlb(out.path("transformation.glb"), gparts, anim.times, anim.poses, extras);
        files.push_back("transformation.glb");
        // Static models: the coloured parts in place, and the transformed model.
        tf::io::writeGlb(out.path("source.glb"), gparts, {}, {}, extras);
        std::vector<tf::io::GltfPart> moved = gparts;
        for (size_t i = 0; i < moved.size(); ++i) {
            const tf::RigidTransform& t = refined.transforms[i];
            moved[i].mesh.transform(tf::Affine{{{{t.rotation[0][0], t.rotation[1][0], t.rotation[2][0]},
                                                 {t.rotation[0][1], t.rotation[1][1], t.rotation[2][1]},
                                                 {t.rotation[0][2], t.rotation[1][2], t.rotation[2][2]}}},
                                               t.translation});
            moved[i].pivot = t.apply(moved[i].pivot);
        }
        tf::io::writeGlb(out.path("transformed.glb"), moved, {}, {}, extras);
        files.push_back("source.glb");
        files.push_back("transformed.glb");
        // The prepared target model (scaled, turned and aligned like the skeleton), in the
        // frame of transformed.glb: to judge the design against, and the viewer's ghost.
        std::string targetBytes;
        if (in.hasTargetModel) {
            tf::io::GltfPart tp;
            tp.name = "target";
            tp.mesh = prep.targetModel;
            tp.colour = {{0.7f, 0.7f, 0.7f, 1.0f}};
            tf::io::writeGlb(out.path("target.glb"), {tp}, {}, {}, extras);
            files.push_back("target.glb");
            std::ifstream tglb(out.path("target.glb"), std::ios::binary);
            targetBytes.assign((std::istreambuf_iterator<char>(tglb)), std::istreambuf_iterator<char>());
        }
        // Each node's TRS at the start and the end of the clip, for scripts that check a player.
        json poseSource = json::object(), poseTransformed = json::object();
        const glm::dmat3 C = tf::io::sourceToGltfMatrix(scene.up);
        auto trs = [&C](const tf::RigidTransform& w, const tf::Vec3& pivot) {
            const tf::RigidTransform g = tf::io::inFrame(w, C);
            const glm::dquat q = glm::normalize(glm::quat_cast(g.rotation));
            return json{{"translation", vec(g.apply(C * pivot))}, {"rotation", {q.x, q.y, q.z, q.w}}};
        };
        for (size_t i = 0; i < names.size(); ++i) {
            poseSource[names[i]] = trs(anim.poses.front()[i], pivots[i]);
            poseTransformed[names[i]] = trs(anim.poses.back()[i], pivots[i]);
        }
        poses = {{"frame", "glTF: Y up, metres; node translation and XYZW rotation"},
                 {"source", poseSource},
                 {"transformed", poseTransformed}};
        // Part masks and pictures, by the Embree renderer.
        const auto t5 = clock::now();
        Design design;
        design.names = names;
        for (size_t i = 0; i < names.size(); ++i) {
            design.parts.meshes.push_back(parts.meshes[i]);
            design.parts.colours.push_back({{gparts[i].colour[0], gparts[i].colour[1], gparts[i].colour[2]}});
        }
        design.pivots = pivots;
        design.times = anim.times;
        design.poses = anim.poses;
        design.up = scene.up;
        std::map<std::string, std::string> meta = {{"transformable/version", version},
                                                   {"transformable/scene", scene.name},
                                                   {"transformable/seed", std::to_string(scene.annealing.seed)},
                                                   {"transformable/options", provenance.dump()}};
        writeMasks(out.path("masks.exr"), design, "transformed", 640, 480, 9, meta);
        files.push_back("masks.exr");
        tf::io::writePng(out.path("preview.png"),
                         tf::previewPicture(design.parts, anim.poses.back(), in.hasTargetModel ? &prep.targetModel : nullptr,
                                            tf::picturesOptionsFor(scene.up)),
                         meta);
        files.push_back("preview.png");
        tf::PicturesOptions sheet = tf::picturesOptionsFor(scene.up);
        sheet.panelWidth = sheet.panelHeight = 300;
        sheet.samplesPerAxis = 2;
        tf::io::writePng(out.path("frames.png"), tf::framesPicture(design.parts, anim.times, anim.poses, pivots, sheet), meta);
        files.push_back("frames.png");
        if (tf::io::viewerAvailable()) {
            std::ifstream glb(out.path("transformation.glb"), std::ios::binary);
            const std::string bytes((std::istreambuf_iterator<char>(glb)), std::istreambuf_iterator<char>());
            tf::io::writeViewerHtml(out.path("viewer.html"), bytes, scene.name + ": transformable", targetBytes);
            files.push_back("viewer.html");
        } else if (!a.quiet) {
            std::cerr << "transformable: note: built without node and npm, so no viewer.html" << std::endl;
        }
        picturesSeconds = since(t5);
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
        json deferred = json::array();
        for (int g : anim.deferred) deferred.push_back(tree.groups[size_t(g)].name);
        json split = json::array();
        for (int g : anim.split) split.push_back(tree.groups[size_t(g)].name);
        planning = {{"groups", tree.groups.size()},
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
                    {"seconds", since(t4)}};
        // The paper's own figure for this scene, when it is one of the paper's (PaperFigures.h).
        if (const tf::PaperTable1Row* paper = tf::paperTable1(scene.name)) planning["paper_level2_seconds"] = paper->level2Seconds;
        // Checked by voxel probes on the animation as a glTF player samples it (decision 13).
        const tf::CheckResult& c = anim.check;  // animate's own check of the animation it kept
        check = checkJson(c, names, "voxel probes of the part meshes voxelized again, one voxel layer peeled off each part");
        // The end pose measured honestly, with no pair excused (docs/design.md decision 12).
        const tf::PoseOverlap endPose = tf::measurePoseOverlap(checkParts.solids, anim.poses.back());
        addEndPose(check, endPose);
        if (!a.quiet && endPose.maxPenetrationVoxels > 1.0)
            std::cerr << "transformable: warning: " << a.out << ": the transformed pose overlaps: "
                      << 100.0 * endPose.overlapFraction << " % of the part volume lies inside another part, up to "
                      << endPose.maxPenetrationVoxels << " voxels deep (see check)"
                      << std::endl;
        collisionFree = c.collisionFree;
        if (!a.quiet)
            std::cerr << "plan: order " << order.dump() << ", level 2 " << anim.level2Seconds << " s; check: "
                      << checkSummary(c)
                      << " over " << c.framesChecked << " frames" << std::endl;
    }

    json report;
    json command = json::array();
    for (int i = 0; i < argc; ++i) command.push_back(argv[i]);
    report["transformable"] = {{"version", TRANSFORMABLE_VERSION}, {"git_commit", TRANSFORMABLE_GIT_COMMIT},
                               {"command", command}};
    report["scene"] = tf::io::sceneToJson(scene);
    const tf::MeshDiagnostics& sd = source.diagnostics;
    report["inputs"] = {{"source", {{"file", scene.source},
                                    {"vertices", sd.vertices},
                                    {"triangles", sd.triangles},
                                    {"closed", sd.closed},
                                    {"shells", sd.shells},
                                    {"inside_test", tf::toString(source.solid.insideTest)},
                                    {"volume", source.solid.volume()}}},
                        {"target", {{"skeleton", scene.target.skeleton},
                                    {"format", in.targetFormat},
                                    {"bones", prep.target.realBoneCount()},
                                    {"virtual_bones", prep.target.virtualBoneCount()},
                                    {"model", scene.target.model}}},
                        {"scale", prep.scale},
                        {"ds", prep.ds},
                        {"resolution", scene.resolution},
                        {"voxel_size", source.solid.lattice.h},
                        {"lattice_origin", {source.solid.lattice.origin.x, source.solid.lattice.origin.y, source.solid.lattice.origin.z}},
                        {"voxels", source.solid.size()}};
    report["inputs"]["source"]["fidelity"] = fidelityJson(ps.sourceFidelity);
    if (ps.search.ran()) report["inputs"]["resolution_search"] = searchJson(ps.search, scene.resolutionAuto);
    if (in.hasTargetModel) {
        report["inputs"]["target"]["model_vertices"] = target.diagnostics.vertices;
        report["inputs"]["target"]["model_inside_test"] = tf::toString(target.solid.insideTest);
        report["inputs"]["target"]["fidelity"] = fidelityJson(ps.targetFidelity);
    }
    report["options"] = {{"method", tf::toString(method)},
                         {"seed", scene.annealing.seed},
                         {"iterations", scene.annealing.maxIterations},
                         {"resolution", scene.resolution},
                         {"volume", tf::toString(scene.volume)},
                         {"sites", tf::toString(scene.sites)},
                         {"without", tf::termsToString(without)},
                         {"threads", threadCap},  // the cap applied; 0: all cores
                         {"kerf", scene.kerfVoxels}};
    report["objective"] = {{"Q1", r.terms.q1}, {"Q2", r.terms.q2}, {"Q3", r.terms.q3},
                           {"Q4", r.terms.q4}, {"Q5", r.terms.q5}, {"Q6", r.terms.q6}, {"Q7", r.terms.q7}, {"total", r.terms.total()}};
    report["segmentation"] = {{"method", tf::toString(method)},
                              {"volume", tf::toString(scene.volume)},
                              {"parts", r.bones.size()},
                              {"iterations", r.iterations},
                              {"status", tf::toString(r.status)},
                              {"seconds", r.seconds},
                              {"seconds_per_iteration", r.secondsPerIteration},
                              {"initial_energy", r.initialEnergy}};
    if (const tf::PaperTable1Row* paper = tf::paperTable1(scene.name))
        report["segmentation"]["paper_seconds_per_iteration"] = paper->secondsPerIteration;
    report["quality"] = {{"end_pose_overlap_fraction", quality.endPoseOverlapFraction},
                         {"target_precision", quality.targetPrecision},
                         {"target_recall", quality.targetRecall},
                         {"target_iou", quality.targetIou},
                         {"silhouette_iou", {{"front", quality.silhouette.front},
                                             {"side", quality.silhouette.side},
                                             {"top", quality.silhouette.top}}},
                         {"parts_volume_fraction", quality.partsVolumeFraction},
                         {"source_surface_kept", quality.sourceSurfaceKept},
                         {"largest_part_fraction", quality.largestPartFraction},
                         {"components_per_part", quality.maxComponents},
                         {"components", quality.componentsPerPart},
                         {"self_collision_fraction", quality.endPoseOverlapFraction * quality.partsVolumeFraction}};
    if (restarts > 1)
        report["restarts"] = {{"count", restarts}, {"first_seed", firstSeed}, {"chosen_seed", scene.annealing.seed},
                              {"scores", restartScores}};
    report["refinement"] = {{"method", tf::toString(scene.refine)},
                            {"hollow_voxels", ro.hollowVoxels},
                            {"energy_start", refined.energyStart},
                            {"energy_end", refined.energyEnd},
                            {"sweeps", refined.sweeps},
                            {"changed_voxels", refined.changed},
                            {"left_out_voxels", refined.leftOut},
                            {"reattached_voxels", refined.reattached},
                            {"seconds", refined.seconds}};
    report["parts"] = partList;
    if (plan) {
        report["planning"] = planning;
        report["check"] = check;
        report["poses"] = poses;
    }
    report["timings"] = {{"load", ps.loadSeconds},    {"prepare", ps.prepareSeconds}, {"voxelize", ps.voxelizeSeconds}, {"fidelity", ps.fidelitySeconds},
                         {"segment", r.seconds},      {"export", extractSeconds},  {"pictures", picturesSeconds},
                         {"total", since(t0)}};
    files.push_back("report.json");
    report["files"] = files;
    writeText(out.path("report.json"), report.dump(2) + "\n");
    out.commit();
    if (!collisionFree) {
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
    const tf::CheckSolids parts = tf::voxelizeParts(meshes, lattice, hollow, objs);
    if (!quiet)
        for (int i : parts.thin) std::cerr << "check: note: " << objs[size_t(i)] << " is thinner than a voxel; it is not probed" << std::endl;
    const std::vector<tf::Solid>& solids = parts.solids;
    const auto checker = tf::makeCheckChecker(solids);
    std::vector<std::pair<double, double>> windows;
    for (const auto& s : report["planning"]["segments"]) windows.push_back({s["start"].get<double>(), s["end"].get<double>()});
    const tf::CheckResult c = tf::checkAnimation(anim.times, anim.poses, anim.pivots, windows, *checker);
    report["check"] = checkJson(c, anim.names,
                                "voxel probes of the part meshes re-voxelized from parts/*.obj, one voxel layer peeled off "
                                "each part; poses from transformation.glb");
    const tf::PoseOverlap endPose = tf::measurePoseOverlap(solids, anim.poses.back());
    addEndPose(report["check"], endPose);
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
