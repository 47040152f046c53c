// DesignFolder.h: a finished run as an output folder, and the folder read back.
//
// writeDesignFolder takes a prepared scene and runDesign's result (Pipeline.h) and writes the
// folder that `segment` and `run` leave: parts/*.obj, parts.vdb, skeleton.json and
// energy.csv; with planning also transformation.glb, source.glb, transformed.glb,
// target.glb, masks.exr, preview.png, frames.png and viewer.html; and report.json last,
// which records the run's provenance, options, figures and files (README, "Results to open").
// Everything goes to a hidden folder beside the destination, which
// OutputFolder::commit moves into place: a failed or interrupted run leaves no partial
// output.
//
// readDesignFolder and checkDesignFolder serve `render` and `check`: they read a finished
// folder from its files alone (transformation.glb, parts/*.obj, report.json).
//
// Preconditions: the RunResult comes from runDesign on the same PreparedScene and is not
// Cancelled; with `plan` it holds the animation.
#pragma once

#include "transformable/CheckAnimation.h"
#include "transformable/Pictures.h"
#include "transformable/Segment.h"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cstdint>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace transformable {
struct PreparedScene;
struct RunResult;
struct FidelityResult;
struct ResolutionSearch;
}  // namespace transformable

namespace transformable::io {

// An output folder written atomically: results go to a hidden folder beside `dir` until
// commit() renames it into place; destroyed uncommitted, the hidden folder is removed.
class OutputFolder {
public:
    // Throws InputError when `dir` exists (without `force`) or would hold one of `inputs`.
    OutputFolder(const std::string& dir, bool force, const std::vector<std::string>& inputs);
    ~OutputFolder();
    OutputFolder(const OutputFolder&) = delete;
    OutputFolder& operator=(const OutputFolder&) = delete;

    void open();  // creates the hidden folder (RuntimeFailure when it cannot)
    std::string path(const std::string& name) const;  // a file in the hidden folder
    void commit();                                    // moves it to `dir`, replacing what was there
    const std::string& dir() const { return dir_; }

private:
    std::string dir_, tmp_;
    bool force_;
    bool committed_ = false;
};

// A finished design as the pictures need it: parts in source coordinates and the animation.
struct PosedDesign {
    std::vector<std::string> names;
    PictureParts parts;
    std::vector<Vec3> pivots;
    std::vector<double> times;
    std::vector<std::vector<RigidTransform>> poses;  // [keyframe][part]
    std::string up = "y";                            // the source's up axis (scene key `up`)
};

// The parts' pose for a view: "source", "transformed" or "time=T" (InputError otherwise).
std::vector<RigidTransform> viewPose(const PosedDesign& d, const std::string& view);

struct MasksOptions {
    std::string view = "transformed";  // source, transformed or time=T
    int width = 640;                   // pixels
    int height = 480;
    int samplesPerPixel = 9;           // rounded to a square number of samples
};
// Renders the view into masks.exr at `path` (the camera framed on the whole animation, so
// masks of different times line up; `metadata` goes into the header); returns the render.
Image writeMasks(const std::string& path, const PosedDesign& d, const MasksOptions& options,
                 const std::map<std::string, std::string>& metadata);

// report.json figures of a mesh's fidelity (Fidelity.h) and of a resolution search.
nlohmann::json fidelityJson(const FidelityResult& f);
nlohmann::json searchJson(const ResolutionSearch& s, bool automatic);

struct DesignFolderOptions {
    std::vector<std::string> command;     // the command line, recorded in report.json
    unsigned without = 0;                 // the objective terms left out (RunOptions::terms = AllTerms & ~without)
    SegmentMethod method = SegmentMethod::Annealing;  // RunOptions::method
    int threads = 0;                      // the thread cap applied (0: all cores)
    uint64_t firstSeed = 0;               // the scene's seed before --restarts and redesigns
    int restarts = 1;                     // RunOptions::restarts
    std::vector<std::pair<double, double>> scalesTried;  // with target.scale "fit": (factor, score) of each size tried (report.json target_scale)
    std::vector<bool> scalesAssemblable;  // ... and whether its first design can be put together
    bool plan = true;                     // RunOptions::plan: the animation's files too
    std::chrono::steady_clock::time_point started = std::chrono::steady_clock::now();  // for timings.total
};

struct DesignFolderResult {
    nlohmann::json report;            // report.json as written
    std::vector<std::string> files;   // the files written, relative to the folder
    std::vector<std::string> notes;   // what a user should know (a file not written, and why)
    double exportSeconds = 0.0;       // part extraction and the design's files
    double picturesSeconds = 0.0;     // masks.exr, preview.png, frames.png, viewer.html
};

// Writes the design into `out` (opened) and its report.json; the caller commits.
DesignFolderResult writeDesignFolder(OutputFolder& out, const PreparedScene& scene, const RunResult& design,
                                     const DesignFolderOptions& options = {});

// A finished folder's design for pictures, and the provenance metadata of its report.
struct DesignFolder {
    PosedDesign design;
    std::map<std::string, std::string> metadata;  // transformable/version, options, seed, scene
    nlohmann::json report;
};
// Reads report.json, transformation.glb and parts/*.obj of `dir` (InputError naming the
// file when one is missing or malformed).
DesignFolder readDesignFolder(const std::string& dir);

struct FolderCheck {
    CheckResult check;              // voxel probes of the animation, as `run` checked it
    PoseOverlap endPose;            // the transformed pose with no pair excused
    std::vector<std::string> thin;  // part files thinner than a voxel, not probed
};
// Checks a finished `run` folder again from its files alone (voxel probes of the part
// meshes voxelized again, docs/design.md decision 13) and rewrites report.json's `check`
// with the result (atomically).
FolderCheck checkDesignFolder(const std::string& dir);

}  // namespace transformable::io
