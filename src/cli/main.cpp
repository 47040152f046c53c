// The transformable command line: verbs wire the library's stages together and handle
// files. Exit status: 0 success, 1 a failure at run time, 2 bad usage or bad input.
// Errors are one line "transformable: error: <file>: <what>" on stderr; data on stdout.
#include "transformable/Error.h"
#include "transformable/Pipeline.h"
#include "transformable/Prepare.h"
#include "transformable/Animate.h"
#include "transformable/ExtractParts.h"
#include "transformable/io/GltfIO.h"
#include "transformable/Segment.h"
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
#include <iomanip>
#include <iostream>
#include <sstream>

namespace tf = transformable;
using nlohmann::json;

namespace {

json vec(const tf::Vec3& v) { return json::array({v.x, v.y, v.z}); }

void printError(const std::string& file, const std::string& what) {
    std::cerr << "transformable: error: " << (file.empty() ? "" : file + ": ") << what << std::endl;
}

std::string fmt(double v) {
    std::ostringstream s;
    s << std::setprecision(6) << v;
    return s.str();
}

std::string fmt(const tf::Vec3& v) { return "(" + fmt(v.x) + ", " + fmt(v.y) + ", " + fmt(v.z) + ")"; }


void printMesh(const char* label, const std::string& path, const tf::TriangleMesh& mesh, size_t meshesInFile) {
    const tf::MeshDiagnostics d = tf::diagnose(mesh);
    std::cout << label << ": " << path << "\n"
              << "  " << d.vertices << " vertices, " << d.triangles << " triangles";
    if (meshesInFile) std::cout << ", " << meshesInFile << " meshes in the file";
    std::cout << ", " << d.shells << " shells\n"
              << "  closed: " << (d.closed ? "yes" : "no") << " (" << d.boundaryEdges << " boundary edges, "
              << d.nonManifoldEdges << " non-manifold edges), consistently oriented: "
              << (d.consistentlyOriented ? "yes" : "no") << " (" << d.inconsistentEdges << " inconsistent edges), "
              << d.degenerateTriangles << " degenerate triangles\n"
              << "  bounding box " << fmt(d.bounds.min) << " - " << fmt(d.bounds.max) << ", signed volume "
              << fmt(d.signedVolume) << "\n";
}

void printSkeleton(const tf::Skeleton& s) {
    std::cout << "  " << s.joints.size() << " joints, " << s.bones.size() << " bones (" << s.realBoneCount()
              << " real, " << s.virtualBoneCount() << " virtual), " << s.pairCount()
              << " mirrored joint pairs, root '" << s.joints[size_t(s.root)].name << "'\n";
    for (const auto& b : s.bones) {
        std::cout << "    " << (b.isVirtual ? "virtual " : "bone    ") << std::left << std::setw(18) << b.name
                  << std::right << ' ' << s.joints[size_t(b.from)].name << " -> " << s.joints[size_t(b.to)].name << "\n";
    }
    for (const auto& j : s.joints)
        if (j.symmetry == tf::Symmetry::Left)
            std::cout << "    pair    " << j.name << " / " << s.joints[size_t(j.mirror)].name << "\n";
}

int runPrepare(const std::string& scenePath, bool asJson) {
    const tf::Scene scene = tf::io::readScene(scenePath);
    const tf::io::SceneInputs in = tf::io::loadSceneInputs(scene);
    const tf::PrepareResult r =
        tf::prepare(in.source, in.target, in.hasTargetModel ? &in.targetModel : nullptr, tf::prepareOptionsFor(scene));
    for (const auto& w : in.warnings) std::cerr << "transformable: warning: " << scene.target.skeleton << ": " << w << "\n";
    if (asJson) {
        json j;
        j["scene"] = scene.name;
        j["target"] = tf::io::skeletonToJson(r.target);
        j["embedded"] = tf::io::skeletonToJson(r.embedded);
        j["scale"] = r.scale;
        j["ds"] = r.ds;
        j["dt"] = r.dt;
        j["source_bbox"] = json::array({vec(r.sourceBounds.min), vec(r.sourceBounds.max)});
        j["symmetry_plane"] = {{"normal", vec(r.plane.normal)}, {"point", vec(r.plane.point)}};
        j["embedded_joints_moved"] = r.embeddedJoints;
        std::cout << j.dump(2) << std::endl;
        return 0;
    }
    std::cout << "scene: " << scene.name << " (" << scene.file << ")\n";
    printMesh("source", scene.source, in.source, in.sourceMeshesInFile);
    std::cout << "target skeleton: " << scene.target.skeleton << " (" << in.targetFormat << ")\n";
    if (in.importedRealBones != in.target.realBoneCount())
        std::cout << "  " << in.importedRealBones << " real bones in the file, reduced by target.include / target.max_bones\n";
    printSkeleton(r.target);
    if (in.hasTargetModel) printMesh("target model", scene.target.model, in.targetModel, 0);
    std::cout << "scale Ds/Dt = " << fmt(r.scale) << " (Ds " << fmt(r.ds) << ", Dt " << fmt(r.dt) << ")\n"
              << "symmetry plane: normal " << fmt(r.plane.normal) << " through " << fmt(r.plane.point) << "\n"
              << "embedding moved " << r.embeddedJoints << " of " << r.embedded.joints.size()
              << " joints into the source bounding box\n";
    return 0;
}


struct MeasureArgs {
    std::string a, b, transform, vdb;
    long long resolution = 128;
    double voxelSize = 0.0;
    std::string volume = "exact";
    bool json = false;
};

int runMeasure(const MeasureArgs& m) {
    const auto start = std::chrono::steady_clock::now();
    tf::RigidTransform tb;
    if (!m.transform.empty()) {
        std::istringstream in(m.transform);
        double v[7];
        for (double& x : v)
            if (!(in >> x)) throw tf::InputError("", "--transform-b: expected 7 numbers \"tx ty tz qw qx qy qz\"");
        std::string rest;
        if (in >> rest) throw tf::InputError("", "--transform-b: expected 7 numbers, got more");
        const double qn = std::sqrt(v[3] * v[3] + v[4] * v[4] + v[5] * v[5] + v[6] * v[6]);
        if (!(qn > 1e-12) || !std::isfinite(qn)) throw tf::InputError("", "--transform-b: the quaternion is zero or not finite");
        tb = tf::RigidTransform::fromQuaternion(v[3], v[4], v[5], v[6], tf::Vec3(v[0], v[1], v[2]));
    }
    const tf::VolumeMode mode = m.volume == "bbox" ? tf::VolumeMode::BoundingBox : tf::VolumeMode::Exact;
    const tf::TriangleMesh meshA = tf::io::readMesh(m.a).mesh;
    tf::VoxelizeOptions oa;
    oa.resolution = m.resolution;
    oa.voxelSize = m.voxelSize;
    const tf::VoxelizeResult va = tf::voxelize(meshA, oa, m.a);
    tf::VoxelizeResult vb;
    if (!m.b.empty()) {
        vb = tf::voxelizeLike(tf::io::readMesh(m.b).mesh, va.solid, m.b);
    }
    auto solidVolume = [&](const tf::Solid& s) {
        return mode == tf::VolumeMode::Exact ? s.volume() : tf::overlap(s, s, {}, mode).intersection;
    };
    json j;
    auto describe = [&](const std::string& file, const tf::VoxelizeResult& v) {
        return json{{"file", file},
                    {"volume", solidVolume(v.solid)},
                    {"closed", v.diagnostics.closed},
                    {"consistently_oriented", v.diagnostics.consistentlyOriented},
                    {"shells", v.diagnostics.shells},
                    {"overlapping_shells", v.overlappingShells},
                    {"reoriented_triangles", v.reorientedTriangles},
                    {"inside_test", tf::toString(v.solid.insideTest)}};
    };
    j["a"] = describe(m.a, va);
    size_t active = va.solid.size();
    if (!m.b.empty()) {
        j["b"] = describe(m.b, vb);
        const tf::OverlapResult r = tf::overlap(va.solid, vb.solid, tb, mode);
        j["intersection"] = r.intersection;
        j["difference"] = r.difference;
        active += vb.solid.size();
    }
    if (!m.vdb.empty()) {
        tf::io::writeSolidVdb(m.vdb, va.solid, "a",
                              {{"transformable_version", TRANSFORMABLE_VERSION}, {"source", m.a},
                               {"inside_test", tf::toString(va.solid.insideTest)}});
        j["vdb"] = m.vdb;
    }
    j["volume_mode"] = m.volume;
    j["voxel_size"] = va.solid.lattice.h;
    j["active_voxels"] = active;
    j["seconds"] = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (m.json) {
        std::cout << j.dump(2) << std::endl;
        return 0;
    }
    auto row = [](const std::string& k, const std::string& v) { std::cout << std::left << std::setw(16) << k << v << "\n"; };
    row("voxel size", fmt(va.solid.lattice.h));
    row("A", m.a);
    row("  volume", fmt(j["a"]["volume"].get<double>()) + " (" + m.volume + ")");
    row("  closed", va.diagnostics.closed ? "yes" : "no");
    row("  inside test", std::string(tf::toString(va.solid.insideTest)) + (va.overlappingShells ? " (overlapping shells, union counted once)" : ""));
    if (!m.b.empty()) {
        row("B", m.b);
        row("  volume", fmt(j["b"]["volume"].get<double>()) + " (" + m.volume + ")");
        row("  closed", vb.diagnostics.closed ? "yes" : "no");
        row("  inside test", std::string(tf::toString(vb.solid.insideTest)) + (vb.overlappingShells ? " (overlapping shells, union counted once)" : ""));
        row("intersection", fmt(j["intersection"].get<double>()));
        row("difference", fmt(j["difference"].get<double>()));
    }
    row("active voxels", std::to_string(active));
    row("seconds", fmt(j["seconds"].get<double>()));
    return 0;
}

std::atomic<bool> gInterrupted{false};
extern "C" void onSignal(int) { gInterrupted = true; }

struct SegmentArgs {
    std::string scene, out, volume, method = "sa", without, sites;
    long long seed = -1, iterations = -1, resolution = -1;
    int threads = 0;
    double timeLimit = 0.0;
    bool quiet = false, force = false;
};

std::string csvNumber(double v) {
    std::ostringstream s;
    s << std::setprecision(9) << v;
    return s.str();
}

// Results go to a temporary folder beside DIR, renamed into place when complete.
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

void writeText(const std::string& path, const std::string& text) {
    std::ofstream out(path, std::ios::binary);
    out << text;
    if (!out) throw tf::RuntimeFailure(path, "write failed");
}

int runSegment(const SegmentArgs& a, int argc, char** argv, bool plan) {
    using clock = std::chrono::steady_clock;
    const auto t0 = clock::now();
    auto since = [](clock::time_point t) { return std::chrono::duration<double>(clock::now() - t).count(); };
    tf::Scene scene = tf::io::readScene(a.scene);
    if (a.seed >= 0) scene.annealing.seed = uint64_t(a.seed);
    if (a.iterations > 0) scene.annealing.maxIterations = a.iterations;
    if (a.resolution > 0) {
        scene.resolution = a.resolution;
        scene.voxelSize = 0.0;
    }
    if (!a.volume.empty()) scene.volume = a.volume;
    if (!a.sites.empty()) scene.sites = a.sites;
    const unsigned without = tf::parseTerms(a.without, "--without");
    std::unique_ptr<tbb::global_control> threads;
    if (a.threads > 0)
        threads = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, size_t(a.threads));
    OutputFolder out(a.out, a.force, {a.scene, scene.source, scene.target.skeleton, scene.target.model});

    const tf::PreparedScene ps = tf::prepareScene(scene);  // bad input fails here, before any output
    out.open();
    const tf::io::SceneInputs& in = ps.inputs;
    const tf::PrepareResult& prep = ps.prepared;
    const tf::VoxelizeResult& source = ps.source;
    const tf::VoxelizeResult& target = ps.target;
    const tf::SegmentInput si = ps.segmentInput();
    tf::SegmentOptions so;
    so.objective.weights = scene.weights;
    so.objective.volume = scene.volume == "bbox" ? tf::VolumeMode::BoundingBox : tf::VolumeMode::Exact;
    so.objective.terms = tf::AllTerms & ~without;
    so.objective.sites = scene.sites == "segment" ? tf::SiteKind::Segment : tf::SiteKind::Point;
    so.method = a.method == "naive" ? tf::SegmentMethod::Naive : tf::SegmentMethod::Annealing;
    so.maxIterations = scene.annealing.maxIterations;
    so.energyThreshold = scene.annealing.energyThreshold;
    so.seed = scene.annealing.seed;
    so.moveRadius = scene.annealing.moveRadius;
    so.timeLimitSeconds = a.timeLimit;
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
    const tf::SegmentResult r = tf::segment(si, so);
    if (!a.quiet && so.method == tf::SegmentMethod::Annealing) std::fprintf(stderr, "\n");
    if (r.status == tf::SegmentStatus::Cancelled) {
        std::cerr << "transformable: interrupted; nothing written" << std::endl;
        return 130;
    }

    // Outputs.
    const auto t3 = clock::now();
    tf::Objective sitesOf(source.solid, si.target, prep.target, prep.plane, prep.ds, so.objective);
    const tf::PartExtraction parts = tf::extractParts(source.solid, r.labeling, sitesOf.sites(r.skeleton),
                                                      tf::ExtractOptions{scene.kerfVoxels, 3});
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
                            {"volume", r.labeling.volume(i, source.solid)},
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

    json planning, check;
    bool collisionFree = true;
    if (plan) {
        const auto t4 = clock::now();
        const tf::KinematicTree tree = tf::buildKinematics(r.skeleton, r.bones, r.transforms);
        const auto embree = tf::makeEmbreeChecker(parts.meshes);
        tf::AnimateOptions ao;
        ao.epsRotationDeg = scene.planning.epsRotationDeg;
        ao.epsLength = scene.planning.epsLength;
        ao.fps = scene.planning.fps;
        ao.ds = prep.ds;
        ao.voxelSize = source.solid.lattice.h;
        ao.sagittalNormal = prep.plane.normal;
        ao.planner.seed = scene.annealing.seed;
        ao.planner.cancelled = [] { return gInterrupted.load(); };
        if (!a.quiet) std::cerr << "plan: " << tree.groups.size() << " joint groups" << std::endl;
        const tf::Animation anim = tf::animate(tree, *embree, source.solid, r.labeling, ao);
        if (anim.cancelled || gInterrupted) {
            std::cerr << "transformable: interrupted; nothing written" << std::endl;
            return 130;
        }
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
        const json extras = {{"generator", "transformable " + version},
                             {"scene", scene.name},
                             {"seed", scene.annealing.seed},
                             {"resolution", scene.resolution},
                             {"volume", scene.volume},
                             {"method", a.method}};
        tf::io::writeGlb(out.path("transformation.glb"), gparts, anim.times, anim.poses, extras);
        files.push_back("transformation.glb");
        // Static models: the coloured parts in place, and the transformed model.
        tf::io::writeGlb(out.path("source.glb"), gparts, {}, {}, extras);
        std::vector<tf::io::GltfPart> moved = gparts;
        for (size_t i = 0; i < moved.size(); ++i) {
            moved[i].mesh.transform(tf::Affine{{{{r.transforms[i].rotation[0][0], r.transforms[i].rotation[1][0], r.transforms[i].rotation[2][0]},
                                                 {r.transforms[i].rotation[0][1], r.transforms[i].rotation[1][1], r.transforms[i].rotation[2][1]},
                                                 {r.transforms[i].rotation[0][2], r.transforms[i].rotation[1][2], r.transforms[i].rotation[2][2]}}},
                                               r.transforms[i].translation});
            moved[i].pivot = r.transforms[i].apply(moved[i].pivot);
        }
        tf::io::writeGlb(out.path("transformed.glb"), moved, {}, {}, extras);
        files.push_back("source.glb");
        files.push_back("transformed.glb");
        json order = json::array(), segments = json::array();
        std::vector<std::pair<double, double>> windows;
        for (int g : anim.level1.order) order.push_back(tree.groups[size_t(g)].name);
        for (const auto& gm : anim.groups) {
            json unavoidable = json::array();
            for (const auto& pr : gm.unavoidable) unavoidable.push_back({names[size_t(pr.first)], names[size_t(pr.second)]});
            json endContacts = json::array();
            for (const auto& pr : gm.endContacts) endContacts.push_back({names[size_t(pr.first)], names[size_t(pr.second)]});
            segments.push_back({{"group", gm.name},
                                {"status", tf::toString(gm.status)},
                                {"start", gm.start},
                                {"end", gm.end},
                                {"iterations", gm.iterations},
                                {"collision_checks", gm.checks},
                                {"tree_nodes", gm.nodes},
                                {"waypoints", gm.waypoints},
                                {"seconds", gm.seconds},
                                {"unavoidable_contacts", unavoidable},
                                {"contacts_at_ends", endContacts}});
            windows.push_back({gm.start, gm.end});
        }
        planning = {{"groups", tree.groups.size()},
                    {"order", order},
                    {"tree_nodes", anim.level1.nodes},
                    {"tree_edges", anim.level1.edges},
                    {"level1_cost", anim.level1.pathCost},
                    {"level1_seconds", anim.level1Seconds},
                    {"level2_seconds", anim.level2Seconds},
                    {"duration", anim.times.back()},
                    {"keyframes", anim.times.size()},
                    {"segments", segments},
                    {"seconds", since(t4)},
                    {"paper_level2_seconds_car_robot", 92.13}};
        // Checked by voxel probes, not by the planner's Embree test (decision 13).
        const auto voxels = tf::makeVoxelChecker(source.solid, r.labeling, 1);
        const auto touching = tf::makeVoxelChecker(source.solid, r.labeling, 0);
        const tf::CheckResult c = tf::checkAnimation(anim.times, anim.poses, pivots, windows, *voxels, 4, touching.get());
        json first = json::array();
        for (const auto& f : c.first) first.push_back({{"time", f.first}, {"parts", {names[size_t(f.second.first)], names[size_t(f.second.second)]}}});
        check = {{"collision_free", c.collisionFree},
                 {"in_path_collisions", c.inPathCollisions},
                 {"frames_checked", c.framesChecked},
                 {"resample_factor", 4},
                 {"method", "voxel probes: along a move, one voxel layer peeled off each part; at its ends, the whole parts"},
                 {"first_collisions", first}};
        collisionFree = c.collisionFree;
        if (!a.quiet)
            std::cerr << "plan: order " << order.dump() << ", level 2 " << anim.level2Seconds << " s; check: "
                      << (c.collisionFree ? "collision-free" : std::to_string(c.inPathCollisions) + " in-path collisions")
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
                        {"voxel_size", source.solid.lattice.h},
                        {"voxels", source.solid.size()}};
    if (in.hasTargetModel) {
        report["inputs"]["target"]["model_vertices"] = target.diagnostics.vertices;
        report["inputs"]["target"]["model_inside_test"] = tf::toString(target.solid.insideTest);
    }
    report["options"] = {{"method", a.method},
                         {"seed", scene.annealing.seed},
                         {"iterations", scene.annealing.maxIterations},
                         {"resolution", scene.resolution},
                         {"volume", scene.volume},
                         {"sites", scene.sites},
                         {"without", tf::termsToString(without)},
                         {"threads", a.threads},
                         {"kerf", scene.kerfVoxels}};
    report["objective"] = {{"Q1", r.terms.q1}, {"Q2", r.terms.q2}, {"Q3", r.terms.q3},
                           {"Q4", r.terms.q4}, {"Q5", r.terms.q5}, {"total", r.terms.total()}};
    report["segmentation"] = {{"method", a.method == "naive" ? "naive" : "sa"},
                              {"volume", scene.volume},
                              {"parts", r.bones.size()},
                              {"iterations", r.iterations},
                              {"status", tf::toString(r.status)},
                              {"seconds", r.seconds},
                              {"seconds_per_iteration", r.secondsPerIteration},
                              {"initial_energy", r.initialEnergy},
                              {"paper_seconds_per_iteration_car_robot", 16.09}};
    report["quality"] = {{"target_iou", r.quality.targetIou},
                         {"self_collision_fraction", r.quality.selfCollisionFraction},
                         {"parts_volume_fraction", r.quality.partsVolumeFraction}};
    report["parts"] = partList;
    if (plan) {
        report["planning"] = planning;
        report["check"] = check;
    }
    report["timings"] = {{"load", ps.loadSeconds},    {"prepare", ps.prepareSeconds}, {"voxelize", ps.voxelizeSeconds},
                         {"segment", r.seconds},      {"export", extractSeconds},  {"total", since(t0)}};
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
    std::ifstream in(reportPath);
    if (!in) throw tf::InputError(reportPath, "no such file (is this the output folder of `transformable run`?)");
    json report;
    try {
        report = json::parse(in);
    } catch (const json::exception& e) {
        throw tf::InputError(reportPath, std::string("invalid JSON: ") + e.what());
    }
    if (!report.contains("planning") || !report.contains("inputs"))
        throw tf::InputError(reportPath, "has no planning section (written by `transformable run`, not `segment`?)");
    const tf::io::GltfAnimation anim = tf::io::readGlbAnimation((fs::path(dir) / "transformation.glb").string());
    const double h = report["inputs"]["voxel_size"].get<double>();
    std::vector<tf::Solid> solids;
    for (const std::string& name : anim.names) {
        const std::string obj = (fs::path(dir) / "parts" / (name + ".obj")).string();
        tf::VoxelizeOptions o;
        o.voxelSize = h;
        solids.push_back(tf::voxelize(tf::io::readMesh(obj).mesh, o, obj).solid);
    }
    const auto checker = tf::makeVoxelChecker(solids, 1);
    const auto touching = tf::makeVoxelChecker(solids, 0);
    std::vector<std::pair<double, double>> windows;
    for (const auto& s : report["planning"]["segments"]) windows.push_back({s["start"].get<double>(), s["end"].get<double>()});
    const tf::CheckResult c = tf::checkAnimation(anim.times, anim.poses, anim.pivots, windows, *checker, 4, touching.get());
    json first = json::array();
    for (const auto& f : c.first)
        first.push_back({{"time", f.first}, {"parts", {anim.names[size_t(f.second.first)], anim.names[size_t(f.second.second)]}}});
    report["check"] = {{"collision_free", c.collisionFree},
                       {"in_path_collisions", c.inPathCollisions},
                       {"frames_checked", c.framesChecked},
                       {"resample_factor", 4},
                       {"method", "voxel probes of the part meshes re-voxelized from parts/*.obj (one voxel layer peeled "
                                  "off along a move, whole at its ends); poses from transformation.glb"},
                       {"first_collisions", first}};
    const std::string tmp = reportPath + ".partial";
    writeText(tmp, report.dump(2) + "\n");
    std::error_code ec;
    fs::rename(tmp, reportPath, ec);
    if (ec) throw tf::RuntimeFailure(reportPath, "cannot update: " + ec.message());
    if (!quiet)
        std::cerr << "check: " << (c.collisionFree ? "collision-free" : std::to_string(c.inPathCollisions) + " in-path collisions")
                  << " over " << c.framesChecked << " frames" << std::endl;
    return c.collisionFree ? 0 : 1;
}

// `batch MANIFEST --out DIR`: runs the jobs of shard I of N, each into DIR/<out>; a job whose
// report.json is already complete is skipped (so a rerun resumes), and a failed job does not
// stop the others.
int runBatch(const std::string& manifestPath, const std::string& outDir, const std::string& shard, bool quiet, int argc,
             char** argv) {
    namespace fs = std::filesystem;
    std::ifstream in(manifestPath);
    if (!in) throw tf::InputError(manifestPath, "no such file");
    json manifest;
    try {
        manifest = json::parse(in);
    } catch (const json::exception& e) {
        throw tf::InputError(manifestPath, std::string("invalid JSON: ") + e.what());
    }
    if (!manifest.is_object() || !manifest.contains("jobs") || !manifest["jobs"].is_array())
        throw tf::InputError(manifestPath, "expected {\"jobs\": [...]}");
    long long index = 0, count = 1;
    if (!shard.empty()) {
        const size_t slash = shard.find('/');
        try {
            if (slash == std::string::npos) throw std::invalid_argument("no slash");
            index = std::stoll(shard.substr(0, slash));
            count = std::stoll(shard.substr(slash + 1));
        } catch (const std::exception&) {
            throw tf::InputError("", "--shard: expected I/N, got '" + shard + "'");
        }
        if (count < 1 || index < 0 || index >= count) throw tf::InputError("", "--shard: need 0 <= I < N, got '" + shard + "'");
    }
    const fs::path base = fs::absolute(fs::path(manifestPath)).parent_path();
    // Validate every job before running any.
    struct Job {
        SegmentArgs args;
        bool plan = true;
        std::string name;
    };
    std::vector<Job> jobs;
    const json& list = manifest["jobs"];
    for (size_t k = 0; k < list.size(); ++k) {
        const std::string where = "jobs[" + std::to_string(k) + "]";
        const json& j = list[k];
        if (!j.is_object() || !j.contains("scene") || !j["scene"].is_string() || !j.contains("out") || !j["out"].is_string())
            throw tf::InputError(manifestPath, where + ": needs \"scene\" and \"out\" strings");
        for (auto it = j.begin(); it != j.end(); ++it)
            if (it.key() != "scene" && it.key() != "out" && it.key() != "options" && it.key() != "verb")
                throw tf::InputError(manifestPath, where + "." + it.key() + ": unknown key");
        Job job;
        job.name = j["out"].get<std::string>();
        if (job.name.empty() || job.name.find('/') != std::string::npos || job.name == "." || job.name == "..")
            throw tf::InputError(manifestPath, where + ".out: must be a plain folder name");
        const fs::path scene(j["scene"].get<std::string>());
        job.args.scene = (scene.is_absolute() ? scene : base / scene).lexically_normal().string();
        job.args.out = (fs::path(outDir) / job.name).string();
        job.args.quiet = true;
        job.args.force = true;
        const std::string verb = j.value("verb", "run");
        if (verb != "run" && verb != "segment") throw tf::InputError(manifestPath, where + ".verb: must be \"run\" or \"segment\"");
        job.plan = verb == "run";
        if (j.contains("options")) {
            const json& o = j["options"];
            if (!o.is_object()) throw tf::InputError(manifestPath, where + ".options: expected an object");
            for (auto it = o.begin(); it != o.end(); ++it) {
                const std::string key = it.key(), at = where + ".options." + key;
                const json& v = it.value();
                auto integer = [&] {
                    if (!v.is_number_integer()) throw tf::InputError(manifestPath, at + ": expected an integer");
                    return v.get<long long>();
                };
                auto text = [&] {
                    if (!v.is_string()) throw tf::InputError(manifestPath, at + ": expected a string");
                    return v.get<std::string>();
                };
                if (key == "seed") job.args.seed = integer();
                else if (key == "iterations") job.args.iterations = integer();
                else if (key == "resolution") job.args.resolution = integer();
                else if (key == "threads") job.args.threads = int(integer());
                else if (key == "volume") job.args.volume = text();
                else if (key == "method") job.args.method = text();
                else if (key == "without") job.args.without = text();
                else if (key == "sites") job.args.sites = text();
                else if (key == "time_limit") {
                    if (!v.is_number()) throw tf::InputError(manifestPath, at + ": expected a number");
                    job.args.timeLimit = v.get<double>();
                } else throw tf::InputError(manifestPath, at + ": unknown option");
            }
        }
        jobs.push_back(job);
    }
    fs::create_directories(outDir);
    size_t ran = 0, skipped = 0, failed = 0;
    for (size_t k = 0; k < jobs.size(); ++k) {
        if (static_cast<long long>(k) % count != index) continue;
        const Job& job = jobs[k];
        const fs::path report = fs::path(job.args.out) / "report.json";
        bool complete = false;
        if (fs::exists(report)) {
            try {
                std::ifstream r(report);
                const json j = json::parse(r);
                complete = j.contains("objective") && (!job.plan || j.contains("check"));
            } catch (const std::exception&) {
            }
        }
        if (complete) {
            ++skipped;
            if (!quiet) std::cerr << "batch: " << job.name << ": complete, skipped" << std::endl;
            continue;
        }
        if (gInterrupted) return 130;
        int status = 0;
        try {
            status = runSegment(job.args, argc, argv, job.plan);
        } catch (const tf::Error& e) {
            std::cerr << "transformable: error: " << (e.file().empty() ? "" : e.file() + ": ") << e.what() << std::endl;
            status = dynamic_cast<const tf::InputError*>(&e) ? 2 : 1;
        } catch (const std::exception& e) {
            std::cerr << "transformable: error: " << job.name << ": " << e.what() << std::endl;
            status = 1;
        }
        if (status == 130) return 130;
        ++ran;
        // A run whose check found collisions (1) has written its results: not a failure of the batch.
        const bool written = fs::exists(report);
        if (status != 0 && !written) ++failed;
        if (!quiet) std::cerr << "batch: " << job.name << ": " << (status == 0 ? "done" : written ? "done, check found collisions" : "failed") << std::endl;
    }
    if (!quiet) std::cerr << "batch: " << ran << " run, " << skipped << " skipped, " << failed << " failed" << std::endl;
    return failed ? 1 : 0;
}

// `summarize DIR...`: one row per report.json found in DIR or in its subfolders.
int runSummarize(const std::vector<std::string>& dirs, const std::string& format) {
    namespace fs = std::filesystem;
    std::vector<std::pair<std::string, json>> rows;
    auto add = [&](const fs::path& folder) {
        const fs::path p = folder / "report.json";
        std::ifstream in(p);
        if (!in) return false;
        try {
            rows.push_back({folder.filename().string(), json::parse(in)});
        } catch (const json::exception& e) {
            throw tf::InputError(p.string(), std::string("invalid JSON: ") + e.what());
        }
        return true;
    };
    for (const std::string& d : dirs) {
        if (!fs::is_directory(d)) throw tf::InputError(d, "not a folder");
        if (add(fs::path(d))) continue;
        std::vector<fs::path> subs;
        for (const auto& e : fs::directory_iterator(d))
            if (e.is_directory()) subs.push_back(e.path());
        std::sort(subs.begin(), subs.end());
        for (const auto& s : subs) add(s);
    }
    const std::vector<std::pair<std::string, std::vector<std::string>>> columns = {
        {"run", {}},
        {"scene", {"scene", "name"}},
        {"method", {"segmentation", "method"}},
        {"volume", {"segmentation", "volume"}},
        {"seed", {"options", "seed"}},
        {"resolution", {"options", "resolution"}},
        {"without", {"options", "without"}},
        {"iterations", {"segmentation", "iterations"}},
        {"Q1", {"objective", "Q1"}},
        {"Q2", {"objective", "Q2"}},
        {"Q3", {"objective", "Q3"}},
        {"Q4", {"objective", "Q4"}},
        {"Q5", {"objective", "Q5"}},
        {"total", {"objective", "total"}},
        {"initial_energy", {"segmentation", "initial_energy"}},
        {"target_iou", {"quality", "target_iou"}},
        {"self_collision_fraction", {"quality", "self_collision_fraction"}},
        {"parts_volume_fraction", {"quality", "parts_volume_fraction"}},
        {"seconds_per_iteration", {"segmentation", "seconds_per_iteration"}},
        {"groups", {"planning", "groups"}},
        {"level2_seconds", {"planning", "level2_seconds"}},
        {"collision_free", {"check", "collision_free"}},
        {"in_path_collisions", {"check", "in_path_collisions"}},
    };
    auto cell = [](const json& report, const std::vector<std::string>& path) {
        const json* v = &report;
        for (const auto& k : path) {
            if (!v->is_object() || !v->contains(k)) return std::string();
            v = &(*v)[k];
        }
        if (v->is_string()) return v->get<std::string>();
        if (v->is_number_float()) return csvNumber(v->get<double>());
        return v->dump();
    };
    const bool md = format == "md";
    std::string header, rule;
    for (size_t c = 0; c < columns.size(); ++c) {
        header += (md ? "| " : (c ? "," : "")) + columns[c].first + (md ? " " : "");
        rule += md ? "|---" : "";
    }
    std::cout << header << (md ? "|" : "") << "\n";
    if (md) std::cout << rule << "|\n";
    for (const auto& row : rows) {
        std::string line;
        for (size_t c = 0; c < columns.size(); ++c) {
            std::string v = c == 0 ? row.first : cell(row.second, columns[c].second);
            if (!md && (v.find(',') != std::string::npos || v.find('"') != std::string::npos)) {
                std::string q = "\"";
                for (char ch : v) q += ch == '"' ? std::string("\"\"") : std::string(1, ch);
                v = q + "\"";
            }
            line += (md ? "| " : (c ? "," : "")) + v + (md ? " " : "");
        }
        std::cout << line << (md ? "|" : "") << "\n";
    }
    if (rows.empty()) throw tf::InputError(dirs.front(), "no report.json found");
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"transformable: cut a source model into rigid parts that move into a target figure,\n"
                 "and plan a collision-free animation of the change."};
    app.set_version_flag("--version", std::string("transformable ") + TRANSFORMABLE_VERSION);
    app.require_subcommand(1);

    std::string scenePath;
    bool asJson = false;
    CLI::App* prepare = app.add_subcommand("prepare", "Load a scene and preprocess its target skeleton (paper 3.2)");
    prepare->add_option("SCENE", scenePath, "scene.json")->required();
    prepare->add_flag("--json", asJson, "Print one JSON object instead of a readable summary");

    MeasureArgs margs;
    CLI::App* measure = app.add_subcommand("measure", "Voxelize one or two meshes and measure volumes, V(A ∩ T(B)) and V(A − T(B))");
    measure->add_option("A", margs.a, "first mesh")->required();
    measure->add_option("B", margs.b, "second mesh (optional)");
    measure->add_option("--transform-b", margs.transform, "rigid transform of B: \"tx ty tz qw qx qy qz\" (rotation about B's origin, then translation)");
    auto* res = measure->add_option("--resolution", margs.resolution, "voxels along the longest side of A's bounding box")
                    ->check(CLI::Range(8LL, 2048LL));
    measure->add_option("--voxel-size", margs.voxelSize, "explicit voxel size")->check(CLI::PositiveNumber)->excludes(res);
    measure->add_option("--volume", margs.volume, "exact (voxels) or bbox (the paper's bounding boxes)")
        ->check(CLI::IsMember({"exact", "bbox"}));
    measure->add_option("--vdb", margs.vdb, "also write A as an OpenVDB level set and interior mask to this file");
    measure->add_flag("--json", margs.json, "Print one JSON object");

    SegmentArgs sargs;
    // `segment` and `run` take the same options.
    auto segmentOptions = [&sargs](CLI::App* c) {
        c->add_option("SCENE", sargs.scene, "scene.json")->required();
        c->add_option("--out", sargs.out, "output folder")->required();
        c->add_option("--seed", sargs.seed, "random seed (default: the scene's)")->check(CLI::NonNegativeNumber);
        c->add_option("--threads", sargs.threads, "worker threads (default: all cores)")->check(CLI::Range(1, 256));
        c->add_option("--iterations", sargs.iterations, "Imax (default: the scene's)")->check(CLI::Range(1LL, 100000000LL));
        c->add_option("--resolution", sargs.resolution, "voxels along the longest source side (default: the scene's)")
            ->check(CLI::Range(8LL, 2048LL));
        c->add_option("--volume", sargs.volume, "exact or bbox (default: the scene's)")->check(CLI::IsMember({"exact", "bbox"}));
        c->add_option("--method", sargs.method, "sa (simulated annealing) or naive (paper 5.2)")
            ->check(CLI::IsMember({"sa", "naive"}));
        c->add_option("--without", sargs.without, "terms to leave out, e.g. Q2,Q5");
        c->add_option("--sites", sargs.sites, "point or segment (default: the scene's)")->check(CLI::IsMember({"point", "segment"}));
        c->add_option("--time-limit", sargs.timeLimit, "stop annealing after this many seconds")->check(CLI::NonNegativeNumber);
        c->add_flag("--quiet", sargs.quiet, "no progress line");
        c->add_flag("--force", sargs.force, "replace an existing output folder");
    };
    CLI::App* segmentCmd = app.add_subcommand("segment", "Cut the source into parts by simulated annealing (paper 4) and write them to DIR");
    segmentOptions(segmentCmd);
    CLI::App* runCmd = app.add_subcommand("run", "Segment, plan the animation (paper 3.3), write transformation.glb and check it");
    segmentOptions(runCmd);

    std::string manifest, batchOut, shard;
    bool batchQuiet = false;
    CLI::App* batchCmd = app.add_subcommand("batch", "Run the jobs of a manifest (one shard of them), resuming where reports exist");
    batchCmd->add_option("MANIFEST", manifest, "{\"jobs\": [{\"scene\", \"out\", \"options\", \"verb\"}]}")->required();
    batchCmd->add_option("--out", batchOut, "folder of the job folders")->required();
    batchCmd->add_option("--shard", shard, "I/N: run the jobs k with k mod N = I");
    batchCmd->add_flag("--quiet", batchQuiet, "no per-job lines");
    std::vector<std::string> summarizeDirs;
    std::string summarizeFormat = "csv";
    CLI::App* summarizeCmd = app.add_subcommand("summarize", "Merge report.json files into one CSV or Markdown table");
    summarizeCmd->add_option("DIR", summarizeDirs, "run folders, or folders of run folders")->required();
    summarizeCmd->add_option("--format", summarizeFormat, "csv or md")->check(CLI::IsMember({"csv", "md"}));
    std::string checkDir;
    bool checkQuiet = false;
    CLI::App* checkCmd = app.add_subcommand("check", "Re-check a run's animation from its files with voxel probes");
    checkCmd->add_option("DIR", checkDir, "output folder of `transformable run`")->required();
    checkCmd->add_flag("--quiet", checkQuiet, "no summary line");

    try {
        app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        printError("", e.what());
        return 2;
    }

    try {
        if (*prepare) return runPrepare(scenePath, asJson);
        if (*measure) return runMeasure(margs);
        if (*checkCmd) return runCheck(checkDir, checkQuiet);
        if (*summarizeCmd) return runSummarize(summarizeDirs, summarizeFormat);
        if (*batchCmd) {
            std::signal(SIGINT, onSignal);
            std::signal(SIGTERM, onSignal);
            return runBatch(manifest, batchOut, shard, batchQuiet, argc, argv);
        }
        if (*runCmd) {
            std::signal(SIGINT, onSignal);
            std::signal(SIGTERM, onSignal);
            return runSegment(sargs, argc, argv, true);
        }
        if (*segmentCmd) {
            std::signal(SIGINT, onSignal);
            std::signal(SIGTERM, onSignal);
            return runSegment(sargs, argc, argv, false);
        }
    } catch (const tf::InputError& e) {
        printError(e.file(), e.what());
        return 2;
    } catch (const tf::RuntimeFailure& e) {
        printError(e.file(), e.what());
        return 1;
    } catch (const std::exception& e) {
        printError("", e.what());
        return 1;
    }
    return 0;
}
