// The prepare and measure verbs, and what the verbs share.
#include "Commands.h"

#include "../JsonUtil.h"

#include "transformable/Error.h"
#include "transformable/Pipeline.h"
#include "transformable/Prepare.h"
#include "transformable/Animate.h"
#include "transformable/ExtractParts.h"
#include "transformable/Fidelity.h"
#include "transformable/io/DesignFolder.h"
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


namespace transformable::cli {

std::atomic<bool> gInterrupted{false};
extern "C" void onSignal(int) { gInterrupted = true; }

double parseBytes(const std::string& text, const std::string& flag) {
    char* end = nullptr;
    const double v = std::strtod(text.c_str(), &end);
    double unit = 1.0;
    const std::string suffix = end ? std::string(end) : "";
    if (suffix == "K" || suffix == "k" || suffix == "KiB") unit = 1024.0;
    else if (suffix == "M" || suffix == "m" || suffix == "MiB") unit = 1024.0 * 1024.0;
    else if (suffix == "G" || suffix == "g" || suffix == "GiB") unit = 1024.0 * 1024.0 * 1024.0;
    else if (suffix == "T" || suffix == "t" || suffix == "TiB") unit = 1024.0 * 1024.0 * 1024.0 * 1024.0;
    else if (!suffix.empty()) unit = -1.0;
    if (text.empty() || end == text.c_str() || unit < 0.0 || !std::isfinite(v) || v <= 0.0)
        throw tf::InputError("", flag + " " + text + ": expected a positive size such as 8G, 512M or 1000000");
    return v * unit;
}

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

void printPrepared(const tf::PreparedScene& ps, bool quiet) {
    for (const auto& w : ps.warnings) std::cerr << "transformable: warning: " << w << "\n";
    if (!quiet && ps.scene.resolutionAuto)
        std::cerr << "resolution auto: " << ps.scene.resolution << " (" << ps.search.probes.size() << " probed; source loses "
                  << fmt(100.0 * ps.sourceFidelity.thinLostFraction) << " % of its area on thin features)" << std::endl;
}

int runPrepare(const std::string& scenePath, bool asJson) {
    const tf::Scene scene = tf::io::readScene(scenePath);
    const tf::PreparedScene ps = tf::prepareScene(scene);  // voxelized too, for the fidelity
    const tf::io::SceneInputs& in = ps.inputs;
    const tf::PrepareResult& r = ps.prepared;
    for (const auto& w : in.warnings) std::cerr << "transformable: warning: " << scene.target.skeleton << ": " << w << "\n";
    printPrepared(ps, asJson);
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
        j["resolution"] = ps.scene.resolution;
        j["voxel_size"] = ps.source.solid.lattice.h;
        j["fidelity"] = {{"source", tf::io::fidelityJson(ps.sourceFidelity)}};
        if (ps.hasTarget()) j["fidelity"]["target"] = tf::io::fidelityJson(ps.targetFidelity);
        if (ps.search.ran()) j["resolution_search"] = tf::io::searchJson(ps.search, scene.resolutionAuto);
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
    auto fidelity = [](const char* label, const tf::FidelityResult& f) {
        std::cout << label << fmt(100.0 * f.areaLostFraction) << " % of the area lost (" << fmt(100.0 * f.thinLostFraction)
                  << " % on thin features), " << fmt(100.0 * f.thinFeatureFraction) << " % thinner than two voxels, distance "
                  << fmt(f.meanDistanceVoxels) << " voxels mean, " << fmt(f.maxDistanceVoxels) << " max\n";
    };
    std::cout << "resolution " << ps.scene.resolution << " (voxel size " << fmt(ps.source.solid.lattice.h) << ")\n";
    fidelity("source fidelity: ", ps.sourceFidelity);
    if (ps.hasTarget()) fidelity("target fidelity: ", ps.targetFidelity);
    return 0;
}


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
    const tf::VolumeMode mode = tf::parseVolumeMode(m.volume);  // checked by CLI11
    const tf::TriangleMesh meshA = tf::io::readMesh(m.a).mesh;
    tf::VoxelizeOptions oa;
    oa.resolution = m.resolution;
    oa.voxelSize = m.voxelSize;
    const tf::VoxelizeResult va = tf::voxelize(meshA, oa, m.a);
    tf::VoxelizeResult vb;
    tf::TriangleMesh meshB;
    if (!m.b.empty()) {
        meshB = tf::io::readMesh(m.b).mesh;
        vb = tf::voxelizeLike(meshB, va.solid, m.b);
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
                    {"inside_test", tf::toString(v.solid.insideTest)},
                    {"fidelity", tf::io::fidelityJson(tf::measureFidelity(file == m.a ? meshA : meshB, v.solid))}};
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
    auto lost = [&](const json& f) {
        row("  area lost", fmt(100.0 * f["area_lost_fraction"].get<double>()) + " % (" +
                               fmt(100.0 * f["thin_lost_fraction"].get<double>()) + " % on features thinner than two voxels)");
    };
    lost(j["a"]["fidelity"]);
    if (!m.b.empty()) {
        row("B", m.b);
        row("  volume", fmt(j["b"]["volume"].get<double>()) + " (" + m.volume + ")");
        row("  closed", vb.diagnostics.closed ? "yes" : "no");
        row("  inside test", std::string(tf::toString(vb.solid.insideTest)) + (vb.overlappingShells ? " (overlapping shells, union counted once)" : ""));
        lost(j["b"]["fidelity"]);
        row("intersection", fmt(j["intersection"].get<double>()));
        row("difference", fmt(j["difference"].get<double>()));
    }
    row("active voxels", std::to_string(active));
    row("seconds", fmt(j["seconds"].get<double>()));
    return 0;
}

}  // namespace transformable::cli
