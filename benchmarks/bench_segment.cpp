// Seconds per annealing iteration on car-robot. BM_Anneal runs the real annealer (the
// scene's options, seed 1, to its own stop) at resolution 128 with all five terms, exact
// and bbox in one run, and reports its seconds per iteration beside the paper's 16.09 s
// (Table 1). The others time one objective evaluation (Voronoi labeling, Q1 to Q5) of a
// skeleton whose every joint moved, and the terms alone. BM_Iteration_Exact runs at
// resolutions 64 to 512 (issue 15's series) and reports the voxel count and the process's
// peak resident memory so far (its fixtures are built in increasing resolution, so the
// figure at 512 is that of the largest problem).
//
// Run: build/benchmarks/bench_segment
//      build/benchmarks/bench_segment --benchmark_filter=BM_Iteration_Exact   (the series)
#include "Scenes.h"

#include "transformable/Objective.h"
#include "transformable/Segment.h"

#include <benchmark/benchmark.h>

#include <sys/resource.h>

#include <map>
#include <memory>
#include <random>

using namespace transformable;

namespace {

struct Fixture {
    PreparedScene scene;
    std::vector<Skeleton> states;  // skeletons along a random walk from S0
    const PrepareResult& prepared() const { return scene.prepared; }
    const Solid& source() const { return scene.source.solid; }
    const Solid& target() const { return scene.target.solid; }
};

const Fixture& fixture(int resolution) {
    static std::map<int, std::unique_ptr<Fixture>> cache;
    auto& f = cache[resolution];
    if (f) return *f;
    f = std::make_unique<Fixture>();
    f->scene = bench::loadScene("car-robot", resolution);
    const PrepareResult& prepared = f->prepared();
    std::mt19937_64 rng(1);
    std::normal_distribution<double> g(0.0, 0.02 * prepared.ds);
    Skeleton s = prepared.embedded;
    const Plane& plane = prepared.plane;
    for (int k = 0; k < 64; ++k) {
        for (auto& j : s.joints) {
            if (j.symmetry == Symmetry::Right) continue;
            j.position = glm::clamp(j.position + Vec3(g(rng), g(rng), g(rng)), prepared.sourceBounds.min,
                                    prepared.sourceBounds.max);
            if (j.symmetry == Symmetry::Central) j.position = plane.project(j.position);
            else s.joints[size_t(j.mirror)].position = plane.mirror(j.position);
        }
        f->states.push_back(s);
    }
    return *f;
}

void iteration(benchmark::State& state, VolumeMode mode, unsigned terms) {
    const Fixture& f = fixture(int(state.range(0)));
    ObjectiveOptions o;
    o.volume = mode;
    o.terms = terms;
    Objective objective(f.source(), &f.target(), f.prepared().target, f.prepared().plane, f.prepared().ds, o);
    size_t k = 0;
    for (auto _ : state) {
        const ObjectiveTerms t = objective.evaluate(f.states[k++ % f.states.size()]);
        benchmark::DoNotOptimize(t.q1 + t.q5);
    }
    state.counters["voxels"] = double(f.source().size());
    state.counters["paper_s_per_iteration"] = 16.09;
    rusage usage{};
    if (getrusage(RUSAGE_SELF, &usage) == 0) state.counters["peak_rss_mb"] = double(usage.ru_maxrss) / 1024.0;
}

void anneal(benchmark::State& state, VolumeMode mode) {
    const Fixture& f = fixture(int(state.range(0)));
    SegmentOptions o = segmentOptionsFor(f.scene.scene, 1);  // as `run` anneals the scene (Pipeline.h)
    o.objective.volume = mode;
    SegmentResult r;
    for (auto _ : state) {
        r = segment(f.scene.segmentInput(), o);
        benchmark::DoNotOptimize(r.terms.q1);
    }
    state.counters["iterations"] = double(r.iterations);
    state.counters["ms_per_iteration"] = 1000.0 * r.secondsPerIteration;
    state.counters["paper_s_per_iteration"] = 16.09;
    state.counters["voxels"] = double(f.source().size());
}

void BM_Anneal_Exact(benchmark::State& s) { anneal(s, VolumeMode::Exact); }
void BM_Anneal_BBox(benchmark::State& s) { anneal(s, VolumeMode::BoundingBox); }

void BM_Iteration_Exact(benchmark::State& s) { iteration(s, VolumeMode::Exact, AllTerms); }
void BM_Iteration_BBox(benchmark::State& s) { iteration(s, VolumeMode::BoundingBox, AllTerms); }
void BM_Terms_Q1toQ4_Exact(benchmark::State& s) { iteration(s, VolumeMode::Exact, TermQ1 | TermQ2 | TermQ3 | TermQ4); }
void BM_Terms_Q5(benchmark::State& s) { iteration(s, VolumeMode::Exact, TermQ5); }

}  // namespace

BENCHMARK(BM_Anneal_Exact)->Arg(128)->Iterations(1)->Unit(benchmark::kSecond);
BENCHMARK(BM_Anneal_BBox)->Arg(128)->Iterations(1)->Unit(benchmark::kSecond);
BENCHMARK(BM_Iteration_Exact)->Arg(64)->Arg(128)->Arg(256)->Arg(512)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Iteration_BBox)->Arg(64)->Arg(128)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Terms_Q1toQ4_Exact)->Arg(128)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Terms_Q5)->Arg(128)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
