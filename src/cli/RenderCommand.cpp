// The render verb, and the part masks and pictures that `run` writes.
#include "Commands.h"

#include "transformable/CheckAnimation.h"
#include "transformable/Error.h"
#include "transformable/Render.h"
#include "transformable/io/GltfIO.h"
#include "transformable/io/ImageIO.h"
#include "transformable/io/MeshIO.h"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iostream>

namespace tf = transformable;

namespace transformable::cli {

std::vector<RigidTransform> viewPose(const PosedParts& d, const std::string& view) {
    if (d.times.empty()) throw tf::InputError("", "the design has no animation");
    if (view == "source") return d.poses.front();
    if (view == "transformed") return d.poses.back();
    if (view.rfind("time=", 0) == 0) {
        char* end = nullptr;
        const std::string num = view.substr(5);
        const double t = std::strtod(num.c_str(), &end);
        if (num.empty() || *end != '\0' || !std::isfinite(t) || t < d.times.front() || t > d.times.back())
            throw tf::InputError("", "--view " + view + ": the time must be a number of seconds in [" +
                                         std::to_string(d.times.front()) + ", " + std::to_string(d.times.back()) + "]");
        return tf::sampleAnimation(d.times, d.poses, d.pivots, t);
    }
    throw tf::InputError("", "--view " + view + ": expected source, transformed or time=T");
}

Image writeMasks(const std::string& path, const PosedParts& d, const std::string& view, int width, int height, int spp,
                 const std::map<std::string, std::string>& metadata) {
    const std::vector<RigidTransform> pose = viewPose(d, view);
    const tf::PicturesOptions po = tf::picturesOptionsFor(d.up);
    // Every keyframe's bounds: one camera for all views.
    const tf::Camera cam = tf::frameBox(tf::animationBounds(d.parts, d.poses), width, height, po.viewDir, 30.0, po.up);
    tf::RenderOptions ro;
    ro.samplesPerAxis = std::max(1, int(std::lround(std::sqrt(double(spp)))));
    const tf::RenderResult r = tf::render(tf::posedItems(d.parts, pose), cam, ro);
    std::map<std::string, std::string> meta = metadata;
    meta["transformable/view"] = view;
    meta["transformable/samples_per_pixel"] = std::to_string(ro.samplesPerAxis * ro.samplesPerAxis);
    tf::io::writeMasksExr(path, r, d.names, cam, meta);
    return tf::toImage(r);
}

namespace {

// Writes `write(tmp)` to a hidden file beside `path`, then renames it into place.
template <class F>
void writeAtomically(const std::string& path, F&& write) {
    namespace fs = std::filesystem;
    const fs::path p(path);
    const std::string tmp = (p.parent_path() / ("." + p.filename().string() + ".partial")).string();
    try {
        write(tmp);
    } catch (...) {
        std::error_code ec;
        fs::remove(tmp, ec);
        throw;
    }
    std::error_code ec;
    fs::rename(tmp, path, ec);
    if (ec) throw tf::RuntimeFailure(path, "cannot move into place: " + ec.message());
}

}  // namespace

int runRender(const RenderArgs& a) {
    namespace fs = std::filesystem;
    if (a.width < 1 || a.height < 1 || a.width > 16384 || a.height > 16384)
        throw tf::InputError("", "--width and --height must be in [1, 16384]");
    if (a.spp < 1 || a.spp > 1024) throw tf::InputError("", "--spp must be in [1, 1024]");
    const std::string reportPath = (fs::path(a.dir) / "report.json").string();
    const json report = readJsonFile(reportPath, "no such file (is this the output folder of `transformable run`?)");
    const tf::io::GltfAnimation anim = tf::io::readGlbAnimation((fs::path(a.dir) / "transformation.glb").string());
    PosedParts d;
    if (report.contains("scene") && report["scene"].contains("up") && report["scene"]["up"].is_string())
        d.up = report["scene"]["up"].get<std::string>();
    d.names = anim.names;
    d.pivots = anim.pivots;
    d.times = anim.times;
    d.poses = anim.poses;
    for (size_t i = 0; i < anim.names.size(); ++i) {
        const std::string obj = (fs::path(a.dir) / "parts" / (anim.names[i] + ".obj")).string();
        d.parts.meshes.push_back(tf::io::readMesh(obj).mesh);
        const auto c = tf::io::partColour(i);
        d.parts.colours.push_back({{c[0], c[1], c[2]}});
    }
    std::map<std::string, std::string> meta;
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
    const std::string out = a.out.empty() ? (fs::path(a.dir) / "masks.exr").string() : a.out;
    Image picture;
    writeAtomically(out, [&](const std::string& tmp) { picture = writeMasks(tmp, d, a.view, a.width, a.height, a.spp, meta); });
    if (!a.png.empty()) writeAtomically(a.png, [&](const std::string& tmp) { tf::io::writePng(tmp, picture, meta); });
    if (!a.quiet) std::cerr << "render: " << a.view << " -> " << out << (a.png.empty() ? "" : " and " + a.png) << std::endl;
    return 0;
}

}  // namespace transformable::cli
