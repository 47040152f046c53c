// The segment, run and check verbs: the command line to the library's pipeline
// (Pipeline.h) and output folder (io/DesignFolder.h), and their lines on stderr.
#include "Commands.h"

#include "transformable/Error.h"
#include "transformable/Pipeline.h"
#include "transformable/io/DesignFolder.h"
#include "transformable/io/SceneIO.h"

#include <tbb/global_control.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <sstream>

namespace tf = transformable;

namespace transformable::cli {

namespace {

std::string checkSummary(const tf::CheckResult& c) {
    if (c.collisionFree) return "collision-free";
    return std::to_string(c.collisions) + " colliding samples (" + std::to_string(c.inPathCollisions) + " inside moves, " +
           std::to_string(c.endCollisions) + " at their ends)";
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

// The scene with the command line's overrides. The flags' names were checked by CLI11 (or
// the manifest reader); they are parsed once here.
tf::Scene sceneFromArgs(const SegmentArgs& a) {
    tf::Scene scene = tf::io::readScene(a.scene);
    if (a.seed >= 0) scene.annealing.seed = uint64_t(a.seed);
    if (a.iterations > 0) scene.annealing.maxIterations = a.iterations;
    if (a.resolution > 0 || a.resolutionAuto) {
        scene.resolution = a.resolution > 0 ? a.resolution : scene.resolution;
        scene.resolutionAuto = a.resolutionAuto;
        scene.voxelSize = 0.0;
    }
    if (!a.volume.empty()) scene.volume = tf::parseVolumeMode(a.volume);
    if (!a.sites.empty()) scene.sites = tf::parseSiteKind(a.sites);
    if (!a.refine.empty()) scene.refine = tf::parseRefinePreset(a.refine);
    if (!a.weights.empty()) scene.weightProfile = tf::parseWeightProfile(a.weights);
    if (a.hollow >= -1.0) scene.hollowVoxels = a.hollow;
    if (a.confine >= -1.0) scene.confineCost = a.confine;
    if (a.regionThickness >= 0.0) scene.regionThickness = a.regionThickness;
    if (a.targetScale > 0.0) {
        scene.target.scale = a.targetScale;
        scene.target.scaleFit = false;
    }
    if (a.targetScaleFit) {
        if (scene.target.model.empty()) throw tf::InputError(scene.file, "--target-scale fit needs a target model");
        scene.target.scaleFit = true;
    }
    if (a.redesigns >= 0) scene.planning.redesigns = a.redesigns;
    if (!a.clear.empty()) scene.clearKept = a.clear == "on";
    if (!a.detach.empty()) scene.planning.detach = a.detach == "on";
    if (a.placementVariant >= 0) scene.placementVariant = uint64_t(a.placementVariant);
    if (a.unlockTries >= 0) scene.unlockTries = a.unlockTries;
    return scene;
}

// The annealer's progress line on stderr, with its ETA; the stage lines start on a new line.
class ProgressLine {
public:
    explicit ProgressLine(bool quiet) : quiet_(quiet) {}
    bool segment(const tf::SegmentProgress& p) {
        if (!quiet_ && (p.seconds - lastPrint_ >= 0.25 || p.iteration == p.maxIterations)) {
            lastPrint_ = p.seconds;
            const double eta = p.seconds / double(p.iteration) * double(p.maxIterations - p.iteration);
            std::fprintf(stderr, "\rsegment: iteration %lld/%lld  energy %.4f  best %.4f  temperature %.3f  ETA %.0f s   ",
                         p.iteration, p.maxIterations, p.energy, p.best, p.temperature, eta);
            std::fflush(stderr);
            open_ = true;
        }
        if (p.iteration <= 1) lastPrint_ = -1.0;
        return !gInterrupted.load();
    }
    void line(const std::string& text) {
        if (quiet_) return;
        if (open_) std::fprintf(stderr, "\n");
        open_ = false;
        std::cerr << text << std::endl;
    }

private:
    bool quiet_;
    bool open_ = false;
    double lastPrint_ = -1.0;
};

}  // namespace

int runSegment(const SegmentArgs& a, int argc, char** argv, bool plan) {
    const auto t0 = std::chrono::steady_clock::now();
    tf::Scene scene = sceneFromArgs(a);
    const tf::SegmentMethod method = tf::parseSegmentMethod(a.method);
    const unsigned without = tf::parseTerms(a.without, "--without");
    // --threads (or a manifest's "threads"), else SLURM_CPUS_PER_TASK, else all cores (0).
    const int threadCap = a.threads > 0 ? a.threads : threadsFromEnvironment();
    std::unique_ptr<tbb::global_control> threads;
    if (threadCap > 0)
        threads = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, size_t(threadCap));
    tf::io::OutputFolder out(a.out, a.force, {a.scene, scene.source, scene.target.skeleton, scene.target.model});

    tf::PrepareSceneOptions pso;
    if (!a.maxMemory.empty()) pso.maxMemoryBytes = parseBytes(a.maxMemory, "--max-memory");
    tf::PreparedScene ps = tf::prepareScene(scene, pso);  // bad input fails here, before any output
    printPrepared(ps, a.quiet);

    ProgressLine progress(a.quiet);
    tf::RunOptions ro;
    ro.method = method;
    ro.terms = tf::AllTerms & ~without;
    ro.restarts = std::max(1, a.restarts);
    ro.plan = plan;
    // --time-limit covers the whole run: annealing gets what loading left, planning the rest.
    const double loaded = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ro.timeLimitSeconds = a.timeLimit > 0.0 ? std::max(1e-3, a.timeLimit - loaded) : 0.0;
    ro.progress = [&progress](const tf::SegmentProgress& p) { return progress.segment(p); };
    ro.cancelled = [] { return gInterrupted.load(); };
    ro.log = [&progress](const std::string& line) { progress.line(line); };
    tf::ScaleSearch sizes;
    if (scene.target.scaleFit) {
        sizes = tf::searchTargetScale(scene, ro, pso);
        if (sizes.cancelled || gInterrupted) {
            progress.line("");
            std::cerr << "transformable: interrupted; nothing written" << std::endl;
            return 130;
        }
        scene.target.scale = sizes.chosen;
        scene.target.scaleFit = false;
        scene.placementVariant = sizes.variant;  // the variant the search went on to, when the first was locked
        if (ro.timeLimitSeconds > 0.0) ro.timeLimitSeconds = std::max(1e-3, ro.timeLimitSeconds - sizes.seconds);
        ps = tf::prepareScene(scene, pso);
        std::ostringstream line;
        line << "target scale: " << sizes.chosen << " chosen";
        if (sizes.variant != 0) line << ", placement variant " << sizes.variant;
        if (!sizes.chosenAssemblable && tf::unlocks(scene))
            line << " (no size's design can be put together)";
        progress.line(line.str());
    }
    out.open();
    const tf::RunResult d = tf::runDesign(ps, ro);
    if (d.status == tf::RunStatus::Cancelled || gInterrupted) {
        progress.line("");
        std::cerr << "transformable: interrupted; nothing written" << std::endl;
        return 130;
    }

    tf::io::DesignFolderOptions fo;
    fo.command.assign(argv, argv + argc);
    fo.method = method;
    fo.without = without;
    fo.threads = threadCap;
    fo.firstSeed = scene.annealing.seed;
    fo.restarts = ro.restarts;
    for (size_t i = 0; i < sizes.scales.size(); ++i) {
        fo.scalesTried.push_back({sizes.scales[i], sizes.scores[i]});
        fo.scalesAssemblable.push_back(sizes.assemblable[i] != 0);
    }
    fo.plan = plan;
    fo.started = t0;
    const tf::io::DesignFolderResult written = tf::io::writeDesignFolder(out, ps, d, fo);
    if (!a.quiet)
        for (const std::string& note : written.notes) std::cerr << "transformable: note: " << note << std::endl;
    if (plan) {
        if (!a.quiet && !d.endPose.collisionFree())
            std::cerr << "transformable: warning: " << a.out << ": the transformed pose overlaps: "
                      << 100.0 * d.endPose.overlapFraction << " % of the part volume lies inside another part, up to "
                      << d.endPose.maxPenetrationVoxels << " voxels deep (see check)" << std::endl;
        const tf::CheckResult& c = d.animation.check;
        std::ostringstream line;
        line << "plan: order " << written.report["planning"]["order"].dump() << ", level 2 " << d.animation.level2Seconds
             << " s; check: " << checkSummary(c) << " over " << c.framesChecked << " frames";
        progress.line(line.str());
    }
    out.commit();
    if (plan && !d.collisionFree()) {
        std::cerr << "transformable: error: " << a.out << ": the animation is not collision-free (see check in report.json)" << std::endl;
        return 1;
    }
    const tf::SegmentResult& r = d.segmentation;
    if (!a.quiet)
        std::cerr << "segment: " << r.bones.size() << " parts, energy " << r.initialEnergy << " -> " << r.terms.total()
                  << " in " << r.iterations << " iterations (" << tf::toString(r.status) << "), "
                  << r.secondsPerIteration * 1000.0 << " ms per iteration; wrote " << a.out << std::endl;
    return 0;
}

// `check DIR`: re-examines a finished run from its files alone (transformation.glb, the part
// meshes, report.json), with voxel probes, not the planner's Embree test (decision 13).
int runCheck(const std::string& dir, bool quiet) {
    const tf::io::FolderCheck fc = tf::io::checkDesignFolder(dir);
    if (!quiet) {
        for (const std::string& obj : fc.thin) std::cerr << "check: note: " << obj << " is thinner than a voxel; it is not probed" << std::endl;
        std::cerr << "check: " << checkSummary(fc.check) << " over " << fc.check.framesChecked << " frames" << std::endl;
    }
    return fc.check.collisionFree ? 0 : 1;
}

}  // namespace transformable::cli
