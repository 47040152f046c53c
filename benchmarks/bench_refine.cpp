// Seconds the second level (Refine.h) adds, beside the annealer's, on the paper scenes at
// resolution 128: each scene annealed once (its own options, seed 1, to its own stop), then
// BM_Refine/<scene>/<preset> times refineScene for the presets icm, fit and place (hollow 1
// voxel). Counters: the annealer's seconds for the same scene (anneal_s), and the design's
// mean front/side silhouette IoU and end-pose overlap (Quality.h), so that a faster variant
// that designs worse shows. BM_RefineSeries/<resolution> times the default preset (place)
// on car-robot at resolutions 64 to 512, beside the annealer (issue 15's table).
// BM_RefineSized/<scene> times the design `run` makes with the scene's own keys: the size and
// placement variant that the scene's target.scale "fit" search chooses (searched once in the
// setup, which takes minutes), refined with the options runDesign uses (refineOptionsFor).
// BM_LabelSteps/<scene>/<icm|expansion> refines that design with ICM sweeps or alpha-expansion
// cycles, both without the mirror symmetry (counter energy: the energy the refinement ends at).
//
// Run: build/benchmarks/bench_refine
//      build/benchmarks/bench_refine --benchmark_filter=BM_RefineSized   (the sized designs)
//      build/benchmarks/bench_refine --benchmark_filter=BM_RefineSeries   (the series)
//      build/benchmarks/bench_refine --benchmark_filter=BM_LabelSteps     (ICM against expansion)
#include "Scenes.h"

#include "transformable/Pipeline.h"
#include "transformable/Quality.h"
#include "transformable/Refine.h"

#include <benchmark/benchmark.h>

#include <map>
#include <memory>
#include <string>

using namespace transformable;

namespace {

struct Annealed {
    PreparedScene scene;
    SegmentResult segmentation;
    double annealSeconds = 0.0;
};

// The annealer alone on `scene` (seed 1), through the library's pipeline (Pipeline.h): no
// second level, no meshes.
void annealAlone(Annealed& a) {
    PreparedScene oneLevel = a.scene;
    oneLevel.scene.refine = RefinePreset::None;
    oneLevel.scene.annealing.seed = 1;
    RunOptions ro;
    ro.plan = false;
    ro.parts = false;
    RunResult r = runDesign(oneLevel, ro);
    a.segmentation = std::move(r.segmentation);
    a.annealSeconds = a.segmentation.seconds;
}

const Annealed& annealed(const std::string& name, int resolution = 128) {
    static std::map<std::pair<std::string, int>, std::unique_ptr<Annealed>> cache;
    auto& a = cache[{name, resolution}];
    if (a) return *a;
    a = std::make_unique<Annealed>();
    a->scene = bench::loadScene(name, resolution);
    annealAlone(*a);
    return *a;
}

// The scene at 128 as `run` designs it: sized and placed as its fit search chooses, then
// annealed alone (seed 1), as annealed() does.
struct Sized {
    Annealed a;
    double scale = 1.0;
    uint64_t variant = 0;
};

const Sized& sized(const std::string& name) {
    static std::map<std::string, std::unique_ptr<Sized>> cache;
    auto& s = cache[name];
    if (s) return *s;
    s = std::make_unique<Sized>();
    Scene scene = io::readScene(std::string(TRANSFORMABLE_SOURCE_DIR) + "/scenes/" + name + "/scene.json");
    scene.annealing.seed = 1;
    PrepareSceneOptions po;
    po.fidelity = false;
    if (scene.target.scaleFit) {
        RunOptions ro;
        ro.plan = false;
        ro.parts = false;
        const ScaleSearch search = searchTargetScale(scene, ro, po);
        scene.target.scale = search.chosen;
        scene.target.scaleFit = false;
        scene.placementVariant = search.variant;
    }
    s->scale = scene.target.scale;
    s->variant = scene.placementVariant;
    s->a.scene = prepareScene(scene, po);
    annealAlone(s->a);
    return *s;
}

void measure(benchmark::State& state, const Annealed& a, const RefineOptions& o) {
    RefineResult r;
    for (auto _ : state) {
        r = refineScene(a.scene, a.segmentation, o);
        benchmark::DoNotOptimize(r.labeling.label.data());
    }
    QualityInput qi;
    qi.source = &a.scene.source.solid;
    qi.target = a.scene.hasTarget() ? &a.scene.target.solid : nullptr;
    qi.leftRight = a.scene.prepared.plane.normal;
    qi.up = upAxis(a.scene.scene);
    qi.kept = &r.kept;
    qi.labeling = &r.labeling;
    qi.transforms = r.transforms;
    const DesignQuality q = measureDesign(qi);
    state.counters["anneal_s"] = a.annealSeconds;
    state.counters["silhouette"] = 0.5 * (q.silhouette.front + q.silhouette.side);
    state.counters["overlap"] = q.endPoseOverlapFraction;
    state.counters["anneal_ms_per_iteration"] = 1000.0 * a.segmentation.secondsPerIteration;
    state.counters["voxels"] = double(a.scene.source.solid.size());
    state.counters["energy"] = r.energyEnd;
}

void refineBench(benchmark::State& state, const std::string& name, RefinePreset preset, int resolution = 128) {
    measure(state, annealed(name, resolution), refineOptionsFor(preset, 1.0));
}

void sizedBench(benchmark::State& state, const std::string& name) {
    const Sized& s = sized(name);
    measure(state, s.a, refineOptionsFor(s.a.scene.scene));
    state.counters["scale"] = s.scale;
    state.counters["variant"] = double(s.variant);
}

// The labels' steps compared on the sized design: ICM against alpha-expansion, both without
// the mirror symmetry (which the expansion does not take), with the scene's other keys.
void labelStepsBench(benchmark::State& state, const std::string& name, RefineMethod method) {
    const Sized& s = sized(name);
    RefineOptions o = refineOptionsFor(s.a.scene.scene);
    o.symmetric = false;
    o.method = method;
    measure(state, s.a, o);
}

void registerAll() {
    for (const char* scene : {"car-robot", "cylinder-toy", "board-chair"})
        for (auto [label, preset] : {std::pair{"icm", RefinePreset::Icm}, std::pair{"fit", RefinePreset::Fit},
                                     std::pair{"place", RefinePreset::Place}})
            benchmark::RegisterBenchmark((std::string("BM_Refine/") + scene + "/" + label).c_str(),
                                         [scene = std::string(scene), preset = preset](benchmark::State& s) {
                                             refineBench(s, scene, preset);
                                         })
                ->Unit(benchmark::kSecond)
                ->Iterations(2)
                ->UseRealTime();
    for (const char* scene : {"car-robot", "cylinder-toy", "board-chair"})
        benchmark::RegisterBenchmark((std::string("BM_RefineSized/") + scene).c_str(),
                                     [scene = std::string(scene)](benchmark::State& s) { sizedBench(s, scene); })
            ->Unit(benchmark::kSecond)
            ->Iterations(2)
            ->UseRealTime();
    for (const char* scene : {"car-robot", "cylinder-toy", "board-chair"})
        for (auto [label, method] : {std::pair{"icm", RefineMethod::Icm}, std::pair{"expansion", RefineMethod::Expansion}})
            benchmark::RegisterBenchmark((std::string("BM_LabelSteps/") + scene + "/" + label).c_str(),
                                         [scene = std::string(scene), method = method](benchmark::State& s) {
                                             labelStepsBench(s, scene, method);
                                         })
                ->Unit(benchmark::kSecond)
                ->Iterations(1)
                ->UseRealTime();
    for (int resolution : {64, 128, 256, 512})
        benchmark::RegisterBenchmark(("BM_RefineSeries/" + std::to_string(resolution)).c_str(),
                                     [resolution](benchmark::State& s) {
                                         refineBench(s, "car-robot", RefinePreset::Place, resolution);
                                     })
            ->Unit(benchmark::kSecond)
            ->Iterations(1)
            ->UseRealTime();
}

}  // namespace

int main(int argc, char** argv) {
    benchmark::Initialize(&argc, argv);
    registerAll();
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}
