// The render verb: a finished folder's part masks (io/DesignFolder.h), written atomically.
#include "Commands.h"

#include "transformable/Error.h"
#include "transformable/io/DesignFolder.h"
#include "transformable/io/ImageIO.h"

#include <filesystem>
#include <iostream>

namespace tf = transformable;

namespace transformable::cli {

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
    const tf::io::DesignFolder folder = tf::io::readDesignFolder(a.dir);
    const std::string out = a.out.empty() ? (fs::path(a.dir) / "masks.exr").string() : a.out;
    tf::io::MasksOptions mo;
    mo.view = a.view;
    mo.width = a.width;
    mo.height = a.height;
    mo.samplesPerPixel = a.spp;
    Image picture;
    writeAtomically(out, [&](const std::string& tmp) { picture = tf::io::writeMasks(tmp, folder.design, mo, folder.metadata); });
    if (!a.png.empty()) writeAtomically(a.png, [&](const std::string& tmp) { tf::io::writePng(tmp, picture, folder.metadata); });
    if (!a.quiet) std::cerr << "render: " << a.view << " -> " << out << (a.png.empty() ? "" : " and " + a.png) << std::endl;
    return 0;
}

}  // namespace transformable::cli
