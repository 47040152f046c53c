#include "transformable/Pipeline.h"

#include "transformable/Error.h"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <algorithm>
#include <cstdio>

namespace transformable {

PrepareOptions prepareOptionsFor(const Scene& scene) {
    PrepareOptions o;
    o.rotateDeg = scene.target.rotateDeg;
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

AnimateOptions animateOptionsFor(const PreparedScene& ps, uint64_t seed) {
    const PlanningSettings& p = ps.scene.planning;
    AnimateOptions ao;
    ao.epsRotationDeg = p.epsRotationDeg;
    ao.epsLength = p.epsLength;
    ao.fps = p.fps;
    ao.planner.maxIterations = p.maxExpansions;
    ao.attempts = p.attempts;
    ao.ds = ps.prepared.ds;
    ao.voxelSize = ps.source.solid.lattice.h;
    ao.sagittalNormal = ps.prepared.plane.normal;
    ao.planner.seed = seed;
    return ao;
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
    in.up = ps.scene.up == "z" ? Vec3(0, 0, 1) : Vec3(0, 1, 0);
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
