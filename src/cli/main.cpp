// The transformable command line: verbs wire the library's stages together and handle
// files. Exit status: 0 success, 1 a failure at run time, 2 bad usage or bad input.
// Errors are one line "transformable: error: <file>: <what>" on stderr; data on stdout.
#include "Commands.h"

#include "transformable/Error.h"
#include "transformable/Version.h"

#include <CLI/CLI.hpp>

#include <csignal>
#include <string>
#include <vector>

namespace tf = transformable;

using namespace transformable::cli;

namespace {

// The options `segment` and `run` share.
void addSegmentOptions(CLI::App* c, SegmentArgs& sargs) {
    c->add_option("SCENE", sargs.scene, "scene.json")->required();
    c->add_option("--out", sargs.out, "output folder")->required();
    c->add_option("--seed", sargs.seed, "random seed (default: the scene's)")->check(CLI::NonNegativeNumber);
    c->add_option("--threads", sargs.threads, "worker threads (default: $SLURM_CPUS_PER_TASK when it is set, else all cores)")->check(CLI::Range(1, 256));
    c->add_option("--iterations", sargs.iterations, "Imax (default: the scene's)")->check(CLI::Range(1LL, 100000000LL));
    c->add_option_function<std::string>(
         "--resolution",
         [&sargs](const std::string& v) {
             if (v == "auto") {
                 sargs.resolutionAuto = true;
                 return;
             }
             size_t used = 0;
             long long r = -1;
             try {
                 r = std::stoll(v, &used);
             } catch (const std::exception&) {
             }
             if (used != v.size() || r < 8 || r > 2048)
                 throw CLI::ValidationError("--resolution", "must be a whole number from 8 to 2048 or \"auto\", got " + v);
             sargs.resolution = r;
         },
         "voxels along the longest source side, or auto: the smallest from 64 that keeps thin features "
         "(default: the scene's)")
        ->type_name("N|auto");
    c->add_option("--volume", sargs.volume, "exact or bbox (default: the scene's)")->check(CLI::IsMember({"exact", "bbox"}));
    c->add_option("--method", sargs.method, "sa (simulated annealing) or naive (paper 5.2)")
        ->check(CLI::IsMember({"sa", "naive"}));
    c->add_option("--without", sargs.without, "terms to leave out, e.g. Q2,Q5");
    c->add_option("--sites", sargs.sites, "point or segment (default: the scene's)")->check(CLI::IsMember({"point", "segment"}));
    c->add_option("--weights", sargs.weights,
                  "weight profile: paper (the paper's numbers) or design (calibrated for exact volumes, with Q6; "
                  "default: the scene's)")
        ->check(CLI::IsMember({"paper", "design"}));
    c->add_option("--refine", sargs.refine,
                  "second level: icm (per-voxel labels), fit (icm, and each part's transform fitted to the target) "
                  "place (each part first placed globally, then fit) or none (default: the scene's)")
        ->check(CLI::IsMember({"icm", "fit", "place", "none"}));
    c->add_option("--restarts", sargs.restarts,
                  "try this many seeds (the scene's seed and the next ones) and keep the design whose silhouettes "
                  "match the target best (report.json restarts)")
        ->check(CLI::Range(1, 1000));
    c->add_option("--redesigns", sargs.redesigns,
                  "with run: while no planning attempt is collision-free, design again from another seed this many "
                  "times at most (report.json designs; default: the scene's planning.redesigns)")
        ->check(CLI::Range(0, 100));
    c->add_option("--clear", sargs.clear,
                  "with refine place: on leaves out a voxel of the kept surface still inside another part at the end, "
                  "where its part stays one piece (report.json refinement.cleared_voxels); off keeps the whole surface "
                  "(default: the scene's clear)")
        ->check(CLI::IsMember({"on", "off"}));
    c->add_option("--detach", sargs.detach,
                  "with run: on lets a part whose every joint plan fails come off its joint, go round the model and "
                  "come back on at its goal (report.json planning.detached); off keeps every part on its joint "
                  "(default: the scene's planning.detach)")
        ->check(CLI::IsMember({"on", "off"}));
    c->add_option("--placement-variant", sargs.placementVariant,
                  "with refine place: 0 places each part by its best-scoring map, K > 0 a near-best variant; "
                  "restarts and redesigns try the next ones (default: the scene's placement_variant)")
        ->check(CLI::Range(0LL, 9007199254740991LL));
    c->add_option("--unlock-tries", sargs.unlockTries,
                  "with run and refine place: a redesign with a joint group locked in its transformed pose (no "
                  "straight way or turn takes it out) is not planned, the next placement variant is designed "
                  "instead, this many times at most (default: the scene's unlock_tries)")
        ->check(CLI::Range(0, 1000));
    c->add_option("--hollow", sargs.hollow,
                  "parts may be hollow deeper than this many voxels below the surface; -1: solid (default: the scene's)")
        ->check(CLI::Range(-1.0, 1000.0));
    c->add_option("--confine", sargs.confine,
                  "with a refined second level: keep each part to its target bone's region of space (outside "
                  "the target too), at this cost per voxel of its image nearer another bone; -1: off (default: "
                  "the scene's confine, 20)")
        ->check(CLI::Range(-1.0, 1000.0));
    c->add_option("--region-thickness", sargs.regionThickness,
                  "with refine place and a target model: a target voxel's bone is the one whose surface, thickened "
                  "by this fraction of the target's depth along the bone, is nearest; 0: the nearest bone (default: "
                  "the scene's region_thickness, 0.5)")
        ->check(CLI::Range(0.0, 10.0));
    c->add_option_function<std::string>(
         "--target-scale",
         [&sargs](const std::string& v) {
             if (v == "fit") {
                 sargs.targetScaleFit = true;
                 return;
             }
             size_t used = 0;
             double f = 0.0;
             try {
                 f = std::stod(v, &used);
             } catch (const std::exception&) {
             }
             if (used != v.size() || !(f >= 0.01 && f <= 100.0))
                 throw CLI::ValidationError("--target-scale", "must be a number from 0.01 to 100 or \"fit\", got " + v);
             sargs.targetScale = f;
         },
         "size of the target figure, times the paper's Ds/Dt (bounding-box diagonals); above 1 gives the parts "
         "more room; fit: the best of 1, 1.1, ... 1.6 by silhouettes and volume, each designed once more (default: the "
         "scene's target.scale)")
        ->type_name("F|fit");
    c->add_option("--time-limit", sargs.timeLimit,
                  "seconds for the whole run: annealing stops at the limit and planning gets what is left; "
                  "the report says what was reached")
        ->check(CLI::NonNegativeNumber);
    c->add_option("--max-memory", sargs.maxMemory,
                  "refuse up front when the estimated memory exceeds this (e.g. 8G; default half the RAM)");
    c->add_flag("--quiet", sargs.quiet, "no progress line");
    c->add_flag("--force", sargs.force, "replace an existing output folder");
}

// Every verb: its arguments and its subcommand.
struct Verbs {
    std::string scenePath;
    bool asJson = false;
    MeasureArgs margs;
    SegmentArgs sargs;
    std::string manifest, batchOut, shard;
    bool batchQuiet = false;
    std::vector<std::string> summarizeDirs;
    std::string summarizeFormat = "csv";
    std::string checkDir;
    bool checkQuiet = false;
    RenderArgs rargs;
    CLI::App *prepare = nullptr, *measure = nullptr, *segmentCmd = nullptr, *runCmd = nullptr, *batchCmd = nullptr,
             *summarizeCmd = nullptr, *checkCmd = nullptr, *renderCmd = nullptr;

    void define(CLI::App& app);
    int dispatch(int argc, char** argv);
};

void Verbs::define(CLI::App& app) {
    prepare = app.add_subcommand("prepare", "Load a scene and preprocess its target skeleton (paper 3.2)");
    prepare->add_option("SCENE", scenePath, "scene.json")->required();
    prepare->add_flag("--json", asJson, "Print one JSON object instead of a readable summary");

    measure = app.add_subcommand("measure", "Voxelize one or two meshes and measure volumes, V(A ∩ T(B)) and V(A − T(B))");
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

    segmentCmd = app.add_subcommand("segment", "Cut the source into parts by simulated annealing (paper 4) and write them to DIR");
    addSegmentOptions(segmentCmd, sargs);
    runCmd = app.add_subcommand("run", "Segment, plan the animation (paper 3.3), write transformation.glb and check it");
    addSegmentOptions(runCmd, sargs);

    batchCmd = app.add_subcommand("batch", "Run the jobs of a manifest (one shard of them), resuming where reports exist");
    batchCmd->add_option("MANIFEST", manifest, "{\"jobs\": [{\"scene\", \"out\", \"options\", \"verb\"}]}")->required();
    batchCmd->add_option("--out", batchOut, "folder of the job folders")->required();
    batchCmd->add_option("--shard", shard, "I/N: run the jobs k with k mod N = I");
    batchCmd->add_flag("--quiet", batchQuiet, "no per-job lines");
    summarizeCmd = app.add_subcommand("summarize", "Merge report.json files into one CSV or Markdown table");
    summarizeCmd->add_option("DIR", summarizeDirs, "run folders, or folders of run folders")->required();
    summarizeCmd->add_option("--format", summarizeFormat, "csv or md")->check(CLI::IsMember({"csv", "md"}));
    checkCmd = app.add_subcommand("check", "Re-check a run's animation from its files with voxel probes");
    checkCmd->add_option("DIR", checkDir, "output folder of `transformable run`")->required();
    checkCmd->add_flag("--quiet", checkQuiet, "no summary line");

    renderCmd = app.add_subcommand("render", "Render a run's part masks (masks.exr: partId, Z, N, Cryptomatte) with Embree");
    renderCmd->add_option("DIR", rargs.dir, "output folder of `transformable run`")->required();
    renderCmd->add_option("--view", rargs.view, "source, transformed (default) or time=T (seconds into the animation)");
    renderCmd->add_option("--width", rargs.width, "pixels (default 640)");
    renderCmd->add_option("--height", rargs.height, "pixels (default 480)");
    renderCmd->add_option("--spp", rargs.spp, "samples per pixel, on a square grid (default 9)");
    renderCmd->add_option("--out", rargs.out, "EXR file to write (default DIR/masks.exr)");
    renderCmd->add_option("--png", rargs.png, "also write the shaded picture as PNG");
    renderCmd->add_flag("--quiet", rargs.quiet, "no summary line");
}

// Runs the verb parsed; the long ones stop cleanly on Ctrl-C.
int Verbs::dispatch(int argc, char** argv) {
    if (*prepare) return runPrepare(scenePath, asJson);
    if (*measure) return runMeasure(margs);
    if (*checkCmd) return runCheck(checkDir, checkQuiet);
    if (*renderCmd) return runRender(rargs);
    if (*summarizeCmd) return runSummarize(summarizeDirs, summarizeFormat);
    std::signal(SIGINT, onSignal);
    std::signal(SIGTERM, onSignal);
    if (*batchCmd) return runBatch(manifest, batchOut, shard, batchQuiet, argc, argv);
    if (*runCmd) return runSegment(sargs, argc, argv, true);
    if (*segmentCmd) return runSegment(sargs, argc, argv, false);
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"transformable: cut a source model into rigid parts that move into a target figure,\n"
                 "and plan a collision-free animation of the change."};
    app.set_version_flag("--version", std::string("transformable ") + TRANSFORMABLE_VERSION);
    app.require_subcommand(1);
    Verbs verbs;
    verbs.define(app);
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
        return verbs.dispatch(argc, argv);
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
}
