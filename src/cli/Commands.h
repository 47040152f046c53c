// Commands.h (internal to the CLI): the verbs, each a function from parsed options to an
// exit status, and what they share.
#pragma once

#include "transformable/Geometry.h"
#include "transformable/Pictures.h"

#include <nlohmann/json.hpp>

#include <atomic>
#include <map>
#include <string>
#include <vector>

namespace transformable {
struct FidelityResult;
struct ResolutionSearch;
struct PreparedScene;
}  // namespace transformable

namespace transformable::cli {

using nlohmann::json;

// report.json / --json figures of a mesh's fidelity (Fidelity.h) and of a resolution search.
json fidelityJson(const FidelityResult& f);
json searchJson(const ResolutionSearch& s, bool automatic);
// The prepared scene's warnings on stderr, and (unless quiet) the resolution auto chose.
void printPrepared(const PreparedScene& ps, bool quiet);

extern std::atomic<bool> gInterrupted;  // set by SIGINT / SIGTERM
extern "C" void onSignal(int);

struct MeasureArgs {
    std::string a, b, transform, vdb;
    long long resolution = 128;
    double voxelSize = 0.0;
    std::string volume = "exact";
    bool json = false;
};

struct SegmentArgs {
    std::string scene, out, volume, method = "sa", without, sites, maxMemory, refine, weights;
    long long seed = -1, iterations = -1, resolution = -1;
    bool resolutionAuto = false;  // --resolution auto
    double hollow = -2.0;  // below -1: the scene's
    int threads = 0;
    int restarts = 1;  // seeds to try, keeping the best design
    int redesigns = -1;  // below 0: the scene's planning.redesigns
    double timeLimit = 0.0;
    bool quiet = false, force = false;
};

struct RenderArgs {
    std::string dir, view = "transformed", out, png;
    int width = 640, height = 480, spp = 9;
    bool quiet = false;
};

// A finished design as the pictures need it: parts in source coordinates and the animation.
struct PosedParts {
    std::vector<std::string> names;
    PictureParts parts;
    std::vector<Vec3> pivots;
    std::vector<double> times;
    std::vector<std::vector<RigidTransform>> poses;  // [keyframe][part]
    std::string up = "y";                            // the source's up axis (scene key `up`)
};
// The parts' pose for a --view value: source, transformed or time=T (InputError otherwise).
std::vector<RigidTransform> viewPose(const PosedParts& d, const std::string& view);
// Renders `view` of the design into masks.exr at `path` (camera framed on the whole
// animation, so masks of different times line up); returns the render for --png.
Image writeMasks(const std::string& path, const PosedParts& d, const std::string& view, int width, int height, int spp,
                 const std::map<std::string, std::string>& metadata);

void printError(const std::string& file, const std::string& what);
json vec(const Vec3& v);
// "8G", "512M", "1.5T", "100000K" or plain bytes (binary units); InputError naming `flag` otherwise.
double parseBytes(const std::string& text, const std::string& flag);
std::string csvNumber(double v);
void writeText(const std::string& path, const std::string& text);
// Parses a JSON file (InputError with line and column); `missing` is the message when absent.
json readJsonFile(const std::string& path, const std::string& missing = "no such file");

int runPrepare(const std::string& scenePath, bool asJson);
int runMeasure(const MeasureArgs& args);
int runSegment(const SegmentArgs& args, int argc, char** argv, bool plan);  // plan: `run`
int runCheck(const std::string& dir, bool quiet);
int runRender(const RenderArgs& args);
int runBatch(const std::string& manifest, const std::string& outDir, const std::string& shard, bool quiet, int argc,
             char** argv);
int runSummarize(const std::vector<std::string>& dirs, const std::string& format);

}  // namespace transformable::cli
