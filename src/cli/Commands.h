// Commands.h (internal to the CLI): the verbs, each a function from parsed options to an
// exit status, and what they share.
#pragma once

#include "../JsonUtil.h"

#include "transformable/Geometry.h"

#include <nlohmann/json.hpp>

#include <atomic>
#include <string>
#include <vector>

namespace transformable {
struct PreparedScene;
}  // namespace transformable

namespace transformable::cli {

using nlohmann::json;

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
    double confine = -2.0;  // below -1: the scene's
    double regionThickness = -1.0;  // below 0: the scene's region_thickness
    double targetScale = 0.0;  // 0: the scene's target.scale
    bool targetScaleFit = false;  // --target-scale fit
    int threads = 0;
    int restarts = 1;  // seeds to try, keeping the best design
    int redesigns = -1;  // below 0: the scene's planning.redesigns
    std::string clear;   // "on" or "off" ("": the scene's clear)
    std::string detach;  // "on" or "off" ("": the scene's planning.detach)
    long long placementVariant = -1;  // below 0: the scene's placement_variant
    int unlockTries = -1;             // below 0: the scene's unlock_tries
    double timeLimit = 0.0;
    bool quiet = false, force = false;
};

struct RenderArgs {
    std::string dir, view = "transformed", out, png;
    int width = 640, height = 480, spp = 9;
    bool quiet = false;
};

void printError(const std::string& file, const std::string& what);
// "8G", "512M", "1.5T", "100000K" or plain bytes (binary units); InputError naming `flag` otherwise.
double parseBytes(const std::string& text, const std::string& flag);
using internal::csvNumber;
using internal::vec;
using internal::readJsonFile;
using internal::writeText;

int runPrepare(const std::string& scenePath, bool asJson);
int runMeasure(const MeasureArgs& args);
int runSegment(const SegmentArgs& args, int argc, char** argv, bool plan);  // plan: `run`
int runCheck(const std::string& dir, bool quiet);
int runRender(const RenderArgs& args);
int runBatch(const std::string& manifest, const std::string& outDir, const std::string& shard, bool quiet, int argc,
             char** argv);
int runSummarize(const std::vector<std::string>& dirs, const std::string& format);

}  // namespace transformable::cli
