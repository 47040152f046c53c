// The transformable command line: verbs wire the library's stages together and handle
// files. Exit status: 0 success, 1 a failure at run time, 2 bad usage or bad input.
// Errors are one line "transformable: error: <file>: <what>" on stderr; data on stdout.
#include "transformable/Error.h"
#include "transformable/Prepare.h"
#include "transformable/Version.h"
#include "transformable/io/SceneIO.h"
#include "transformable/io/SkeletonIO.h"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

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

tf::PrepareOptions prepareOptions(const tf::Scene& scene) {
    tf::PrepareOptions o;
    o.rotateDeg = scene.target.rotateDeg;
    o.planeNormalGiven = scene.planeNormalGiven;
    o.planeNormal = scene.planeNormal;
    o.planePointGiven = scene.planePointGiven;
    o.planePoint = scene.planePoint;
    return o;
}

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
                  << std::right << s.joints[size_t(b.from)].name << " -> " << s.joints[size_t(b.to)].name << "\n";
    }
    for (const auto& j : s.joints)
        if (j.symmetry == tf::Symmetry::Left)
            std::cout << "    pair    " << j.name << " / " << s.joints[size_t(j.mirror)].name << "\n";
}

int runPrepare(const std::string& scenePath, bool asJson) {
    const tf::Scene scene = tf::io::readScene(scenePath);
    const tf::io::SceneInputs in = tf::io::loadSceneInputs(scene);
    const tf::PrepareResult r =
        tf::prepare(in.source, in.target, in.hasTargetModel ? &in.targetModel : nullptr, prepareOptions(scene));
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
        std::cout << "  simplified from " << in.importedRealBones << " real bones\n";
    printSkeleton(r.target);
    if (in.hasTargetModel) printMesh("target model", scene.target.model, in.targetModel, 0);
    std::cout << "scale Ds/Dt = " << fmt(r.scale) << " (Ds " << fmt(r.ds) << ", Dt " << fmt(r.dt) << ")\n"
              << "symmetry plane: normal " << fmt(r.plane.normal) << " through " << fmt(r.plane.point) << "\n"
              << "embedding moved " << r.embeddedJoints << " of " << r.embedded.joints.size()
              << " joints into the source bounding box\n";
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
