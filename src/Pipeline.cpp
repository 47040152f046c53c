#include "transformable/Pipeline.h"

#include "transformable/Disassemble.h"
#include "transformable/Error.h"
#include "transformable/Kinematics.h"
#include "transformable/Objective.h"

#include "Mix.h"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <algorithm>
#include <cstdio>
#include <sstream>

namespace transformable {

PrepareOptions prepareOptionsFor(const Scene& scene) {
    PrepareOptions o;
    o.rotateDeg = scene.target.rotateDeg;
    o.scale = scene.target.scale;
    o.planeNormalGiven = scene.planeNormalGiven;
    o.planeNormal = scene.planeNormal;
    o.planePointGiven = scene.planePointGiven;
    o.planePoint = scene.planePoint;
    o.sourceName = scene.source;
    o.targetName = scene.target.model.empty() ? scene.target.skeleton : scene.target.model;
    return o;
}

SegmentInput PreparedScene::segmentInput() const {
    SegmentInput si;
    si.source = &source.solid;
    si.target = hasTarget() ? &target.solid : nullptr;
    si.embedded = prepared.embedded;
    si.target_skeleton = prepared.target;
    si.plane = prepared.plane;
    si.sourceBounds = prepared.sourceBounds;
    si.ds = prepared.ds;
    return si;
}

QualityInput qualityInputFor(const PreparedScene& scene, const RefineResult& design) {
    QualityInput qi;
    qi.source = &scene.source.solid;
    qi.target = scene.hasTarget() ? &scene.target.solid : nullptr;
    qi.kept = &design.kept;
    qi.labeling = &design.labeling;
    qi.transforms = design.transforms;
    qi.leftRight = scene.prepared.plane.normal;
    qi.up = upAxis(scene.scene);
    return qi;
}

SegmentOptions segmentOptionsFor(const Scene& scene, uint64_t seed) {
    SegmentOptions so;
    so.objective.weights = effectiveWeights(scene);
    so.objective.up = upAxis(scene);
    so.objective.volume = scene.volume;
    so.objective.sites = scene.sites;
    so.maxIterations = scene.annealing.maxIterations;
    so.energyThreshold = scene.annealing.energyThreshold;
    so.seed = seed;
    so.moveRadius = scene.annealing.moveRadius;
    return so;
}

AnimateOptions animateOptionsFor(const PreparedScene& ps, uint64_t seed) {
    const PlanningSettings& p = ps.scene.planning;
    AnimateOptions ao;
    ao.epsRotationDeg = p.epsRotationDeg;
    ao.epsLength = p.epsLength;
    ao.fps = p.fps;
    ao.planner.maxIterations = p.maxExpansions;
    ao.attempts = p.attempts;
    ao.maxSlide = p.maxSlide;
    ao.detach = p.detach;
    ao.ds = ps.prepared.ds;
    ao.voxelSize = ps.source.solid.lattice.h;
    ao.sagittalNormal = ps.prepared.plane.normal;
    ao.planner.seed = seed;
    return ao;
}

RefineOptions refineOptionsFor(const Scene& scene) {
    RefineOptions ro = refineOptionsFor(scene.refine, scene.hollowVoxels);
    ro.confineCost = scene.confineCost;
    ro.clearKept = ro.clearKept && scene.clearKept;
    if (scene.refine == RefinePreset::Place) ro.regionThickness = scene.regionThickness;
    ro.placeVariant = scene.placementVariant;
    return ro;
}

RefineResult refineScene(const PreparedScene& ps, const SegmentResult& seg, const RefineOptions& options) {
    RefineInput in;
    in.source = &ps.source.solid;
    in.target = ps.hasTarget() ? &ps.target.solid : nullptr;
    in.targetSkeleton = &ps.prepared.target;
    in.bones = seg.bones;
    in.transforms = seg.transforms;
    in.start = &seg.labeling;
    in.plane = ps.prepared.plane;
    in.up = upAxis(ps.scene);
    // Mirror partners: the part whose bone joins the mirror joints of this one's.
    const Skeleton& S = seg.skeleton;
    auto mirrorOf = [&](int j) { return S.joints[size_t(j)].mirror >= 0 ? S.joints[size_t(j)].mirror : j; };
    for (size_t i = 0; i < seg.bones.size(); ++i) {
        const Bone& b = S.bones[size_t(seg.bones[i])];
        int partner = -1;
        for (size_t k = 0; k < seg.bones.size(); ++k) {
            const Bone& c = S.bones[size_t(seg.bones[k])];
            if (c.from == mirrorOf(b.from) && c.to == mirrorOf(b.to)) partner = int(k);
        }
        in.mirror.push_back(partner);
    }
    for (int b : seg.bones) {
        const Bone& bone = seg.skeleton.bones[size_t(b)];
        in.sites.push_back(0.5 * (seg.skeleton.joints[size_t(bone.from)].position + seg.skeleton.joints[size_t(bone.to)].position));
    }
    return refine(in, options);
}

namespace {

// Measured with /usr/bin/time on car-robot `run` at resolutions 128 and 256 (peak RSS
// 157 MB and 462 MB): about 210 bytes per occupied voxel; a margin on top.
constexpr double kBaseBytes = 160e6;
constexpr double kBytesPerLatticeVoxel = 8.0;
constexpr double kBytesPerOccupiedVoxel = 260.0;

void addSolid(MemoryEstimate& e, const MeshDiagnostics& d, double h) {
    if (d.bounds.empty()) return;
    const Vec3 s = d.bounds.size();
    const double lattice = (s.x / h + 4.0) * (s.y / h + 4.0) * (s.z / h + 4.0);
    const double enclosed = d.closed ? std::abs(d.signedVolume) / (h * h * h) + 2.0 * d.area / (h * h) : lattice;
    e.latticeVoxels += lattice;
    e.occupiedVoxels += std::min(lattice, enclosed);
}

// The estimate from the meshes' diagnostics (computed once, whatever the resolutions tried).
MemoryEstimate estimateFrom(const Box3& sourceBox, const MeshDiagnostics& source, const MeshDiagnostics* target,
                            long long resolution, double voxelSize) {
    MemoryEstimate e;
    e.resolution = resolution;
    e.voxelSize = voxelSize > 0.0 ? voxelSize : voxelSizeFor(sourceBox, resolution);
    addSolid(e, source, e.voxelSize);
    if (target) addSolid(e, *target, e.voxelSize);
    e.bytes = kBaseBytes + kBytesPerLatticeVoxel * e.latticeVoxels + kBytesPerOccupiedVoxel * e.occupiedVoxels;
    return e;
}

}  // namespace

MemoryEstimate estimateMemory(const TriangleMesh& source, const TriangleMesh* target, long long resolution,
                              double voxelSize) {
    const MeshDiagnostics t = target ? diagnose(*target) : MeshDiagnostics{};
    return estimateFrom(source.bounds(), diagnose(source), target ? &t : nullptr, resolution, voxelSize);
}

long long fittingResolution(const TriangleMesh& source, const TriangleMesh* target, double budget, long long upTo) {
    const Box3 box = source.bounds();
    const MeshDiagnostics s = diagnose(source), t = target ? diagnose(*target) : MeshDiagnostics{};
    auto fits = [&](long long r) { return estimateFrom(box, s, target ? &t : nullptr, r, 0.0).bytes <= budget; };
    if (upTo < 8 || !fits(8)) return 0;
    long long lo = 8, hi = upTo;  // fits(lo); the estimate grows with the resolution
    while (lo < hi) {
        const long long mid = lo + (hi - lo + 1) / 2;
        if (fits(mid)) lo = mid;
        else hi = mid - 1;
    }
    return lo;
}

double defaultMemoryBudget() {
    const long pages = ::sysconf(_SC_PHYS_PAGES), size = ::sysconf(_SC_PAGE_SIZE);
    if (pages <= 0 || size <= 0) return 4e9;
    return 0.5 * double(pages) * double(size);
}

namespace {

long long roundUp8(double r) { return 8 * (long long)std::ceil(r / 8.0 - 1e-9); }

ResolutionProbe probe(const TriangleMesh& source, const TriangleMesh* target, long long resolution,
                      const ResolutionSearchOptions& o) {
    ResolutionProbe p;
    p.resolution = resolution;
    VoxelizeOptions vo;
    vo.resolution = resolution;
    try {
        const VoxelizeResult s = voxelize(source, vo);
        p.sourceThinLost = measureFidelity(source, s.solid, o.fidelity).thinLostFraction;
        if (target) {
            p.targetThinLost = 1.0;  // until measured: a grid that keeps no voxel of the target
            p.targetThinLost = measureFidelity(*target, voxelizeLike(*target, s.solid).solid, o.fidelity).thinLostFraction;
        }
    } catch (const InputError&) {  // the mesh encloses no voxel at this resolution: all of it lost
        if (p.sourceThinLost == 0.0) p.sourceThinLost = 1.0;
    }
    p.keeps = p.sourceThinLost <= o.threshold && p.targetThinLost <= o.threshold;
    return p;
}

std::string percent(double f) {
    char b[32];
    std::snprintf(b, sizeof b, "%.1f %%", 100.0 * f);
    return b;
}

std::string gib(double bytes) {
    char b[32];
    std::snprintf(b, sizeof b, "%.1f GiB", bytes / 1073741824.0);
    return b;
}

}  // namespace

ResolutionSearch keepingResolution(const TriangleMesh& source, const TriangleMesh* target,
                                   const ResolutionSearchOptions& o) {
    ResolutionSearch r;
    const double budget = o.budget > 0.0 ? o.budget : defaultMemoryBudget();
    r.largestFitting = fittingResolution(source, target, budget, o.upTo);
    long long fails = o.failsAt, keeps = 0;
    for (long long res = std::max<long long>(o.from, 8); res <= r.largestFitting;) {
        r.probes.push_back(probe(source, target, res, o));
        if (r.probes.back().keeps) {
            keeps = res;
            break;
        }
        fails = res;
        if (res == r.largestFitting) break;
        res = std::min(r.largestFitting, roundUp8(1.5 * double(res)));
    }
    while (keeps > 0 && fails > 0 && keeps - fails > 8) {
        const long long mid = roundUp8(0.5 * double(fails + keeps));
        if (mid >= keeps) break;
        r.probes.push_back(probe(source, target, mid, o));
        (r.probes.back().keeps ? keeps : fails) = mid;
    }
    r.resolution = keeps;
    if (keeps > 0) r.bytes = estimateMemory(source, target, keeps).bytes;
    return r;
}

PreparedScene prepareScene(const Scene& scene, const PrepareSceneOptions& options) {
    using clock = std::chrono::steady_clock;
    auto since = [](clock::time_point t) { return std::chrono::duration<double>(clock::now() - t).count(); };
    PreparedScene p;
    p.scene = scene;
    auto t = clock::now();
    p.inputs = io::loadSceneInputs(scene);
    p.loadSeconds = since(t);
    t = clock::now();
    p.prepared = prepare(p.inputs.source, p.inputs.target, p.inputs.hasTargetModel ? &p.inputs.targetModel : nullptr,
                         prepareOptionsFor(scene));
    p.prepareSeconds = since(t);
    const double budget = options.maxMemoryBytes > 0.0 ? options.maxMemoryBytes : defaultMemoryBudget();
    const TriangleMesh* targetModel = p.hasTarget() ? &p.prepared.targetModel : nullptr;
    if (scene.resolutionAuto) {
        if (scene.voxelSize > 0.0) throw InputError(scene.file, "resolution \"auto\" and voxel_size exclude each other");
        ResolutionSearchOptions so;
        so.budget = budget;
        t = clock::now();
        p.search = keepingResolution(p.inputs.source, targetModel, so);
        p.fidelitySeconds += since(t);
        if (p.search.largestFitting == 0)
            throw InputError(scene.file, "resolution auto: not even resolution 8 fits the memory budget of " + gib(budget) +
                                             " (--max-memory)");
        p.scene.resolution = p.search.resolution > 0 ? p.search.resolution : p.search.largestFitting;
        if (p.search.resolution == 0)
            p.warnings.push_back(scene.source + ": resolution auto: no resolution up to " +
                                 std::to_string(p.search.largestFitting) +
                                 " (the largest within the memory budget and 512) keeps the thin features; using it");
    }
    const Scene& used = p.scene;
    const MemoryEstimate est = estimateMemory(p.inputs.source, p.hasTarget() ? &p.prepared.targetModel : nullptr,
                                              used.resolution, used.voxelSize);
    if (est.bytes > budget) {
        char msg[400];
        const TriangleMesh* target = p.hasTarget() ? &p.prepared.targetModel : nullptr;
        const long long fits = used.voxelSize > 0.0 ? 0 : fittingResolution(p.inputs.source, target, budget, used.resolution);
        std::snprintf(msg, sizeof msg,
                      "resolution %lld needs about %.1f GiB (%.3g voxels, %.3g occupied), over the memory budget of "
                      "%.1f GiB (--max-memory); %s",
                      used.resolution, est.bytes / 1073741824.0, est.latticeVoxels, est.occupiedVoxels,
                      budget / 1073741824.0,
                      fits ? ("resolution " + std::to_string(fits) + " would fit").c_str()
                           : used.voxelSize > 0.0 ? "a larger voxel_size would fit" : "no resolution would fit");
        throw InputError(scene.file, msg);
    }
    t = clock::now();
    VoxelizeOptions vo;
    vo.resolution = used.resolution;
    vo.voxelSize = used.voxelSize;
    p.source = voxelize(p.inputs.source, vo, scene.source);
    if (p.hasTarget()) p.target = voxelizeLike(p.prepared.targetModel, p.source.solid, scene.target.model);
    p.voxelizeSeconds = since(t);
    if (!options.fidelity) return p;
    t = clock::now();
    p.sourceFidelity = measureFidelity(p.inputs.source, p.source.solid);
    if (p.hasTarget()) p.targetFidelity = measureFidelity(p.prepared.targetModel, p.target.solid);
    const double lost = std::max(p.sourceFidelity.thinLostFraction, p.targetFidelity.thinLostFraction);
    if (!scene.resolutionAuto && lost > kThinLostThreshold) {
        ResolutionSearchOptions so;
        so.budget = budget;
        so.from = roundUp8(double(used.resolution) + 1.0);
        so.upTo = std::max(std::min<long long>(512, 4 * used.resolution), so.from);  // a few probes at most
        so.failsAt = used.resolution;
        p.search = keepingResolution(p.inputs.source, targetModel, so);
    }
    p.fidelitySeconds += since(t);
    if (!scene.resolutionAuto) {
        auto warn = [&](const std::string& file, const FidelityResult& f) {
            if (f.thinLostFraction <= kThinLostThreshold) return;
            std::string w = file + ": " + percent(f.thinLostFraction) +
                            " of the surface is on features thinner than two voxels that resolution " +
                            std::to_string(used.resolution) + " loses; ";
            if (p.search.resolution > 0)
                w += "resolution " + std::to_string(p.search.resolution) + " keeps them (estimated " + gib(p.search.bytes) +
                     ", or --resolution auto)";
            else
                w += "no resolution up to " + std::to_string(p.search.largestFitting) +
                     " keeps them";
            p.warnings.push_back(w);
        };
        warn(scene.source, p.sourceFidelity);
        if (p.hasTarget()) warn(scene.target.model, p.targetFidelity);
    }
    return p;
}

}  // namespace transformable

// --- runDesign -----------------------------------------------------------------------------

namespace transformable {

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// One design and, once planned, its animation.
struct Candidate {
    uint64_t seed = 0;
    uint64_t variant = 0;  // RefineOptions::placeVariant it was refined with
    SegmentResult segmentation;
    RefineResult refined;
    DesignQuality quality;
    double score = 0.0;
    std::vector<std::string> names;
    PartExtraction parts;
    double extractSeconds = 0.0;
    KinematicTree tree;
    CheckSolids checkParts;
    Animation animation;
    PoseOverlap endPose;  // of its animation's last pose
    double planSeconds = 0.0;
};

class DesignRun {
public:
    DesignRun(const PreparedScene& ps, const RunOptions& o) : ps_(ps), o_(o), t0_(Clock::now()) {}

    RunResult run() {
        RunResult result;
        Candidate best;
        bool have = false;
        for (int k = 0; k < std::max(1, o_.restarts); ++k) {
            Candidate c;
            if (!design(ps_.scene.annealing.seed + uint64_t(k), ps_.scene.placementVariant + uint64_t(k), c))
                return cancelled();
            tries_.push_back(tryOf(c, false));
            // With unlocking, a design that can be put together ranks above every locked one.
            const bool assembles = !unlocking() || c.quality.assemblable();
            const bool bestAssembles = have && (!unlocking() || best.quality.assemblable());
            if (!have || (assembles && !bestAssembles) || (assembles == bestAssembles && c.score > best.score)) {
                best = std::move(c);
                keptTry_ = tries_.size() - 1;
                have = true;
            }
        }
        // A design that cannot be put together is followed by the next variants from the same
        // annealing (the size search's way of looking past a locked placement).
        for (int k = 0; k < o_.seekAssemblable && unlocking() && !best.quality.assemblable() && timeLeft(); ++k) {
            log("design: variant " + std::to_string(best.variant) + " is locked, designing variant " + std::to_string(best.variant + 1));
            const SegmentResult annealed = std::move(best.segmentation);  // the same seed's
            Candidate c;
            if (!design(best.seed, best.variant + 1, c, &annealed)) return cancelled();
            tries_.push_back(tryOf(c, false));
            best = std::move(c);
            keptTry_ = tries_.size() - 1;
        }
        if (o_.parts || o_.plan) extract(best);
        if (o_.plan) {
            // A locked first design gets one planning attempt when a redesign can follow: more
            // attempts did not free one where it was measured (docs/design.md decision 19).
            const bool lockedFirst =
                unlocking() && !best.quality.assemblable() && ps_.scene.planning.redesigns > 0;
            if (!plan(best, keptTry_, lockedFirst)) return cancelled();
            // Only a design that cannot be animated is made again. A one-level design whose own
            // transformed pose collides is kept as it is, as animate() keeps it: a new seed
            // would not part what the method overlaps. A placed one with a target model is not,
            // since the next placement variant is another design, judged by its silhouettes;
            // without a target model (the asset scenes) the rule stays, as a free redesign may
            // be one part holding nearly all (docs/design.md decision 12).
            // Redesign k places the parts by the kept design's variant plus k / 2: the odd ones
            // plan the last placement again from a new seed, the even ones try the next one.
            // With unlocking, a redesign whose design has a locked group is not planned: the
            // next variant is designed in its place (unlock_tries of them in the whole run), and
            // the odd ones plan the last placement again only when it was not locked. Nor is a
            // placement whose transformed pose collides planned again: the next variant follows.
            const bool placed = ps_.scene.refine == RefinePreset::Place && ps_.hasTarget();
            uint64_t variant = best.variant;
            bool lastLocked = unlocking() && !best.quality.assemblable();
            bool lastOverlaps = !best.endPose.collisionFree();
            int skips = 0;
            for (int k = 1; k <= ps_.scene.planning.redesigns && !best.animation.check.collisionFree &&
                            (placed || best.endPose.collisionFree()) && timeLeft();
                 ++k) {
                if (k % 2 == 0 || lastLocked || lastOverlaps) ++variant;
                const uint64_t seed = redesignSeed(ps_.scene.annealing.seed, k);
                Candidate c;
                if (!design(seed, variant, c)) return cancelled();
                tries_.push_back(tryOf(c, true));
                while (unlocking() && !c.quality.assemblable()) {
                    log("redesign " + std::to_string(k) + ": variant " + std::to_string(variant) + " is locked, not planned");
                    if (skips >= ps_.scene.unlockTries || !timeLeft()) break;
                    ++skips;
                    ++variant;
                    const SegmentResult annealed = std::move(c.segmentation);  // the same seed's
                    c = Candidate{};
                    if (!design(seed, variant, c, &annealed)) return cancelled();
                    tries_.push_back(tryOf(c, true));
                }
                lastLocked = unlocking() && !c.quality.assemblable();
                if (lastLocked) continue;
                extract(c);
                if (!plan(c, tries_.size() - 1)) return cancelled();
                lastOverlaps = !c.endPose.collisionFree();
                log("redesign " + std::to_string(k) + ": seed " + std::to_string(c.seed) + ", variant " +
                    std::to_string(c.variant) + ", " + std::to_string(c.animation.check.collisions) + " colliding samples");
                if (c.animation.check.collisions < best.animation.check.collisions) {
                    best = std::move(c);
                    keptTry_ = tries_.size() - 1;
                }
            }
        }
        tries_[keptTry_].kept = true;
        result.seed = best.seed;
        result.placementVariant = best.variant;
        result.segmentation = std::move(best.segmentation);
        result.refined = std::move(best.refined);
        result.quality = best.quality;
        result.tries = tries_;
        result.names = std::move(best.names);
        result.parts = std::move(best.parts);
        result.extractSeconds = best.extractSeconds;
        if (o_.plan) {
            result.endPose = best.endPose;
            result.tree = std::move(best.tree);
            result.checkParts = std::move(best.checkParts);
            result.animation = std::move(best.animation);
            result.planSeconds = best.planSeconds;
        }
        result.seconds = since(t0_);
        return result;
    }

private:
    RunResult cancelled() const {
        RunResult r;
        r.status = RunStatus::Cancelled;
        r.tries = tries_;
        r.seconds = since(t0_);
        return r;
    }
    void log(const std::string& line) const {
        if (o_.log) o_.log(line);
    }
    static DesignTry tryOf(const Candidate& c, bool redesign) {
        DesignTry t;
        t.seed = c.seed;
        t.variant = c.variant;
        t.score = c.score;
        t.redesign = redesign;
        t.lockedGroups = c.quality.lockedGroups;
        t.lockedAtRest = c.quality.lockedAtRest;
        return t;
    }
    // The placement variant makes the design (refine "place"), so a redesign can try another
    // one in place of a locked design; unlock_tries 0 turns this off (locked ones are planned).
    bool unlocking() const { return unlocks(ps_.scene); }
    double remaining() const { return std::max(1e-3, o_.timeLimitSeconds - since(t0_)); }
    bool timeLeft() const { return o_.timeLimitSeconds <= 0.0 || since(t0_) < o_.timeLimitSeconds; }

    SegmentOptions segmentOptions(uint64_t seed) const {
        SegmentOptions so = segmentOptionsFor(ps_.scene, seed);
        so.objective.terms = o_.terms;
        so.method = o_.method;
        so.timeLimitSeconds = o_.timeLimitSeconds > 0.0 ? remaining() : 0.0;
        so.progress = o_.progress;
        return so;
    }

    // Segments (or takes `annealed`, the segmentation of the same seed), refines (with
    // placement variant `variant`) and measures the design of `seed`; false when cancelled.
    bool design(uint64_t seed, uint64_t variant, Candidate& c, const SegmentResult* annealed = nullptr) const {
        c.seed = seed;
        const SegmentInput si = ps_.segmentInput();
        c.segmentation = annealed ? *annealed : segment(si, segmentOptions(seed));
        if (c.segmentation.status == SegmentStatus::Cancelled) return false;
        c.names.clear();
        for (int b : c.segmentation.bones) c.names.push_back(c.segmentation.skeleton.bones[size_t(b)].name);
        RefineOptions ro = refineOptionsFor(ps_.scene);
        // The placement does not depend on the annealed skeleton: the variant is what makes a
        // restart or a redesign another placed design (docs/design.md decision 16).
        c.variant = variant;
        ro.placeVariant = c.variant;
        c.refined = refineScene(ps_, c.segmentation, ro);
        if (ro.method != RefineMethod::None) {
            std::ostringstream line;
            line << "refine: energy " << c.refined.energyStart << " -> " << c.refined.energyEnd << " in "
                 << c.refined.sweeps << " sweeps, " << c.refined.changed << " voxels changed, " << c.refined.leftOut
                 << " left out (" << c.refined.cleared << " of the kept surface, out of another part's way), "
                 << c.refined.seconds << " s";
            log(line.str());
        }
        c.quality = measureDesign(qualityInputFor(ps_, c.refined));
        locks(c);
        c.score = designScore(c.quality, si.target != nullptr);
        return true;
    }

    // The candidate's locks, tested with the check's voxel test on its labels (the part
    // meshes come later, and only for the design planned): the joint groups locked in its
    // transformed pose and the parts locked in the source pose, each logged with the parts
    // its clearest way runs into.
    void locks(Candidate& c) const {
        if (o_.lockedGroupsWith) {
            c.quality.lockedGroups = o_.lockedGroupsWith(c.variant);
            return;
        }
        const KinematicTree tree = buildKinematics(c.segmentation.skeleton, c.segmentation.bones, c.refined.transforms);
        const auto checker = makeCheckChecker(c.refined.kept, c.refined.labeling);
        std::vector<Box3> boxes = c.refined.labeling.bounds;
        boxes.resize(tree.parts.size());
        DisassembleOptions dopt;
        dopt.step = ps_.source.solid.lattice.h;
        std::vector<std::string> groups;
        for (const JointGroup& g : tree.groups) groups.push_back(g.name);
        c.quality.lockedGroups = stuck(disassembleGroups(tree, *checker, boxes, ps_.prepared.plane.normal, dopt), c,
                                       "joint group", groups, "the transformed pose");
        c.quality.lockedAtRest = stuck(disassembleParts(tree, *checker, boxes, dopt), c, "part", c.names, "the source pose");
    }

    // The names (`unitNames`) of the units stuck in `d`, each logged as "<unit> <name> is
    // locked in <pose>; its clearest way (the one running into the fewest parts still there)
    // runs into ...".
    std::vector<std::string> stuck(const DisassembleResult& d, const Candidate& c, const std::string& unit,
                                   const std::vector<std::string>& unitNames, const std::string& pose) const {
        std::vector<std::string> names;
        std::vector<char> present(c.names.size(), 0);  // what is left once the free units are out
        for (size_t u = 0; u < d.units.size(); ++u)
            if (std::find(d.order.begin(), d.order.end(), int(u)) == d.order.end())
                for (int p : d.units[u].parts) present[size_t(p)] = 1;
        for (int u : d.stuck) {
            names.push_back(unitNames[size_t(u)]);
            std::vector<std::string> by;
            size_t fewest = std::numeric_limits<size_t>::max();
            for (size_t w = 0; w < d.blockers[size_t(u)].size(); ++w) {
                std::vector<std::string> on;
                for (int b : d.blockers[size_t(u)][w])
                    if (present[size_t(b)]) on.push_back(c.names[size_t(b)]);
                if (on.size() < fewest) {
                    fewest = on.size();
                    by = on;
                }
            }
            std::string line = "design: " + unit + " " + names.back() + " is locked in " + pose + "; its clearest way runs into";
            for (const auto& b : by) line += " " + b;
            log(line);
        }
        return names;
    }

    // The part meshes: Voronoi labels keep their exact bisector cuts; refined labels and the
    // naive method's blocks are cut along their label masks.
    void extract(Candidate& c) const {
        const auto t = Clock::now();
        const Scene& scene = ps_.scene;
        const bool voronoi = refineOptionsFor(scene.refine, scene.hollowVoxels).method == RefineMethod::None &&
                             o_.method == SegmentMethod::Annealing;
        std::vector<Site> sites;
        if (voronoi) {
            ObjectiveOptions siteOptions = segmentOptions(c.seed).objective;
            siteOptions.terms = 0;  // only the sites are wanted: no term's tables built
            const Objective sitesOf(ps_.source.solid, ps_.hasTarget() ? &ps_.target.solid : nullptr, ps_.prepared.target,
                                    ps_.prepared.plane, ps_.prepared.ds, siteOptions);
            sites = sitesOf.sites(c.segmentation.skeleton);
        }
        c.parts = extractParts(c.refined.kept, c.refined.labeling, voronoi ? &sites : nullptr,
                               ExtractOptions{scene.kerfVoxels, 3});
        c.extractSeconds = since(t);
    }

    // Plans and checks the candidate's animation, recorded in tries_[tryIndex]; false when
    // cancelled. `lockedFirst`: one attempt, if a redesign can follow (its transformed pose is
    // free: a design overlapping there is not made again).
    bool plan(Candidate& c, size_t tryIndex, bool lockedFirst = false) {
        const auto t = Clock::now();
        c.tree = buildKinematics(c.segmentation.skeleton, c.segmentation.bones, c.refined.transforms);
        // The planner plans with the check's own test on the exported part meshes (decision 12).
        c.checkParts = voxelizeParts(c.parts.meshes, ps_.source.solid.lattice, c.refined.leftOut > 0, c.names);
        for (int i : c.checkParts.thin)
            log("check: note: part " + c.names[size_t(i)] + " is thinner than a voxel; it is not probed");
        const auto checker = makeCheckChecker(c.checkParts.solids);
        AnimateOptions ao = animateOptionsFor(ps_, c.seed);
        if (lockedFirst &&
            measurePoseOverlap(c.checkParts.solids, c.tree.pose((1ull << c.tree.groups.size()) - 1)).collisionFree()) {
            ao.attempts = 1;
            log("plan: the design is locked, one attempt before redesigning");
        }
        for (const Solid& part : c.checkParts.solids) ao.partBoxes.push_back(part.bounds);
        ao.planner.cancelled = o_.cancelled;
        ao.log = o_.log;
        if (o_.planJointWith) ao.planJointWith = o_.planJointWith;
        if (o_.timeLimitSeconds > 0.0) ao.timeLimitSeconds = remaining();
        log("plan: " + std::to_string(c.tree.groups.size()) + " joint groups");
        c.animation = animate(c.tree, *checker, c.refined.kept, c.refined.labeling, ao);
        if (c.animation.cancelled || (o_.cancelled && o_.cancelled())) return false;
        const Animation& a = c.animation;
        if (a.attempts.size() > 1)
            log("plan: " + std::to_string(a.attempts.size()) + " attempts (colliding samples " +
                std::to_string(a.attempts.front().collidingSamples) + " in the first), kept attempt " +
                std::to_string(a.kept + 1) + " with " + std::to_string(a.attempts[size_t(a.kept)].collidingSamples));
        c.endPose = measurePoseOverlap(c.checkParts.solids, a.poses.back());
        c.planSeconds = since(t);
        tries_[tryIndex].planned = true;
        tries_[tryIndex].collidingSamples = a.check.collisions;
        return true;
    }

    const PreparedScene& ps_;
    const RunOptions& o_;
    const Clock::time_point t0_;
    std::vector<DesignTry> tries_;
    size_t keptTry_ = 0;
};

}  // namespace

namespace {

// 1 for a design over the overlap goal, so that it ranks below every design within it.
double overGoal(const DesignQuality& q) { return q.endPoseOverlapFraction > kEndPoseOverlapGoal ? 1.0 : 0.0; }

double meanSilhouette(const DesignQuality& q) { return 0.5 * (q.silhouette.front + q.silhouette.side); }

}  // namespace

double designScore(const DesignQuality& q, bool hasTarget) {
    return hasTarget ? meanSilhouette(q) - 2.0 * q.endPoseOverlapFraction - overGoal(q)
                     : -q.endPoseOverlapFraction - overGoal(q);
}

double sizeScore(const DesignQuality& q) {
    return 0.5 * (meanSilhouette(q) + q.targetIou) - 2.0 * q.endPoseOverlapFraction - overGoal(q);
}

bool unlocks(const Scene& scene) { return scene.refine == RefinePreset::Place && scene.unlockTries > 0; }

uint64_t redesignSeed(uint64_t seed, int k) {
    return internal::mix64(seed + uint64_t(k) * internal::kGolden64) & ((uint64_t(1) << 53) - 1);
}

RunResult runDesign(const PreparedScene& scene, const RunOptions& options) {
    return DesignRun(scene, options).run();
}

ScaleSearch searchTargetScale(const Scene& scene, const RunOptions& options, const PrepareSceneOptions& prepareOptions,
                              const std::vector<double>& scales) {
    if (scene.target.model.empty()) throw InputError(scene.file, "target.scale \"fit\" needs a target model");
    if (scales.empty()) throw std::invalid_argument("searchTargetScale: no scales to try");
    RunOptions o = options;
    o.plan = false;
    o.parts = false;
    o.seekAssemblable = 0;
    ScaleSearch s;
    const auto t0 = Clock::now();
    auto sized = [&](double f) {
        Scene x = scene;
        x.target.scale = f;
        x.target.scaleFit = false;
        return x;
    };
    auto limit = [&] {
        if (options.timeLimitSeconds > 0.0) o.timeLimitSeconds = std::max(1e-3, options.timeLimitSeconds - since(t0));
    };
    auto timeUp = [&] { return options.timeLimitSeconds > 0.0 && since(t0) >= options.timeLimitSeconds; };
    for (double f : scales) {
        // A time limit bounds the whole search: each size gets what is left, and once it is
        // spent the sizes not yet tried are skipped (at least one is designed).
        if (!s.scores.empty() && timeUp()) break;
        limit();
        const RunResult r = runDesign(prepareScene(sized(f), prepareOptions), o);
        if (r.status == RunStatus::Cancelled) {
            s.cancelled = true;
            return s;
        }
        s.scales.push_back(f);
        s.scores.push_back(sizeScore(r.quality));
        s.assemblable.push_back(r.quality.assemblable() ? 1 : 0);
        if (o.log) {
            char line[200];
            std::snprintf(line, sizeof line, "target scale %.2f: mean silhouette IoU %.3f, target IoU %.3f, end-pose overlap %.2f %%%s", f,
                          meanSilhouette(r.quality), r.quality.targetIou, 100.0 * r.quality.endPoseOverlapFraction,
                          r.quality.assemblable() ? "" : ", locked");
            o.log(line);
        }
    }
    // The sizes by score, best first (the first tried on ties).
    std::vector<size_t> order(s.scales.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return s.scores[a] > s.scores[b]; });
    s.chosen = s.scales[order[0]];
    s.variant = scene.placementVariant;
    s.chosenAssemblable = s.assemblable[order[0]] != 0;
    if (unlocks(scene) && !s.chosenAssemblable) {
        for (size_t i : order) {
            if (s.assemblable[i]) {
                s.chosen = s.scales[i];
                s.chosenAssemblable = true;
                break;
            }
            if (timeUp()) break;
            limit();
            o.seekAssemblable = scene.unlockTries;
            const RunResult r = runDesign(prepareScene(sized(s.scales[i]), prepareOptions), o);
            o.seekAssemblable = 0;
            if (r.status == RunStatus::Cancelled) {
                s.cancelled = true;
                return s;
            }
            if (r.quality.assemblable()) {
                s.chosen = s.scales[i];
                s.variant = r.placementVariant;
                s.chosenAssemblable = true;
                break;
            }
        }
    }
    s.seconds = since(t0);
    return s;
}

}  // namespace transformable
