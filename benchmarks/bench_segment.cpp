// Seconds per annealing iteration on car-robot. BM_Anneal runs the real annealer (the
// scene's options, seed 1, to its own stop) at resolution 128 with all five terms, exact
// and bbox in one run, and reports its seconds per iteration beside the paper's 16.09 s
// (Table 1). The others time one objective evaluation (Voronoi labeling, Q1 to Q5) of a
// skeleton whose every joint moved, and the terms alone. BM_Iteration_Exact runs at
// resolutions 64 to 512 (issue 15's series) and reports the voxel count and the process's
// peak resident memory so far (its fixtures are built in increasing resolution, so the
// figure at 512 is that of the largest problem).
//
// BM_AnnealSeeds runs the real annealer at 128, 256 and 512 over seeds 1 to 5 (issue 15's
// goals; at 512 at most 300 iterations), BM_AnnealSeeds300 the same at 256 with 512's short
// schedule, BM_AnnealSeedsFull 512 with the scene's whole schedule, and BM_Move one annealer
// move alone, incremental or from scratch, over a fixed walk.
//
// Run: build/benchmarks/bench_segment
//      build/benchmarks/bench_segment --benchmark_filter='BM_AnnealSeeds|BM_Move/'   (the series)
#include "Scenes.h"

#include "transformable/BoneTransform.h"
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

// One joint group (a central joint in the sagittal plane, or a left joint with its mirror)
// moved by an offset drawn as the annealer draws it (radius 0.05 Ds shrunk over the run,
// uniform in the ball).
Skeleton annealerMove(const Skeleton& before, const PrepareResult& p, std::mt19937_64& rng) {
    std::uniform_real_distribution<double> u(0.0, 1.0);
    Skeleton after = before;
    std::vector<int> groups;
    for (size_t j = 0; j < after.joints.size(); ++j)
        if (after.joints[j].symmetry != Symmetry::Right) groups.push_back(int(j));
    Joint& j = after.joints[size_t(groups[size_t(u(rng) * double(groups.size())) % groups.size()])];
    Vec3 offset;
    do offset = Vec3(2 * u(rng) - 1, 2 * u(rng) - 1, 2 * u(rng) - 1);
    while (glm::dot(offset, offset) > 1.0);
    offset *= 0.05 * p.ds * (1.0 - 0.9 * u(rng));
    const Box3& box = p.sourceBounds;
    if (j.symmetry == Symmetry::Central) {
        j.position = p.plane.project(glm::clamp(j.position + offset, box.min, box.max));
    } else {
        j.position = glm::clamp(j.position + offset, box.min, box.max);
        after.joints[size_t(j.mirror)].position = p.plane.mirror(j.position);
    }
    return after;
}

void peakMemory(benchmark::State& state) {
    rusage usage{};
    if (getrusage(RUSAGE_SELF, &usage) == 0) state.counters["peak_rss_mb"] = double(usage.ru_maxrss) / 1024.0;
}

// One annealer iteration (issue 15's series): an annealer move from the current state,
// evaluated, and accepted one time in three (the annealer's own rate over a run at 128 is
// about that), with all five terms as the scene anneals them; incremental (Arg 1) or every
// evaluation from scratch (Arg 0). Counters: the share of voxel bricks and of voxels the
// incremental evaluation re-labelled.
void BM_Move(benchmark::State& state) {
    const Fixture& f = fixture(int(state.range(0)));
    ObjectiveOptions o = segmentOptionsFor(f.scene.scene, 1).objective;
    o.incremental = state.range(1) != 0;
    Objective objective(f.source(), &f.target(), f.prepared().target, f.prepared().plane, f.prepared().ds, o);
    std::mt19937_64 rng(11);
    Skeleton current = f.prepared().embedded;
    objective.evaluate(current);
    double bricks = 0, voxels = 0, moves = 0;
    for (auto _ : state) {
        const Skeleton candidate = annealerMove(current, f.prepared(), rng);
        const ObjectiveTerms t = objective.evaluate(candidate);
        benchmark::DoNotOptimize(t.q1 + t.q5);
        const Objective::Reach r = objective.lastReach();
        if (r.bricks) bricks += double(r.bricksRelabelled) / double(r.bricks);
        voxels += double(r.voxelsRelabelled) / double(f.source().size());
        moves += 1;
        if (rng() % 3 == 0) {
            objective.accept();
            current = candidate;
        }
    }
    state.counters["voxels"] = double(f.source().size());
    state.counters["bricks_relabelled_pct"] = 100.0 * bricks / moves;
    state.counters["voxels_relabelled_pct"] = 100.0 * voxels / moves;
    peakMemory(state);
}

void iteration(benchmark::State& state, VolumeMode mode, unsigned terms) {
    const Fixture& f = fixture(int(state.range(0)));
    ObjectiveOptions o;
    o.volume = mode;
    o.terms = terms;
    o.incremental = false;  // every state is far from the last: a full evaluation each time
    Objective objective(f.source(), &f.target(), f.prepared().target, f.prepared().plane, f.prepared().ds, o);
    size_t k = 0;
    for (auto _ : state) {
        const ObjectiveTerms t = objective.evaluate(f.states[k++ % f.states.size()]);
        benchmark::DoNotOptimize(t.q1 + t.q5);
    }
    state.counters["voxels"] = double(f.source().size());
    state.counters["paper_s_per_iteration"] = 16.09;
    peakMemory(state);
}

enum class Schedule { AsMeasured, Short300, Full };

void anneal(benchmark::State& state, VolumeMode mode, Schedule schedule = Schedule::AsMeasured) {
    const Fixture& f = fixture(int(state.range(0)));
    // As `run` anneals the scene (Pipeline.h), with the seed of Arg 2 (default 1); at 512 at
    // most 300 iterations, as issue 15 measured it (Short300: at any resolution; Full: the
    // scene's whole schedule at any resolution).
    const uint64_t seed = state.range(2) > 0 ? uint64_t(state.range(2)) : 1;
    SegmentOptions o = segmentOptionsFor(f.scene.scene, seed);
    o.objective.volume = mode;
    o.objective.incremental = state.range(1) != 0;
    if ((state.range(0) >= 512 && schedule == Schedule::AsMeasured) || schedule == Schedule::Short300)
        o.maxIterations = std::min<long long>(o.maxIterations, 300);
    SegmentResult r;
    for (auto _ : state) {
        r = segment(f.scene.segmentInput(), o);
        benchmark::DoNotOptimize(r.terms.q1);
    }
    state.counters["iterations"] = double(r.iterations);
    state.counters["ms_per_iteration"] = 1000.0 * r.secondsPerIteration;
    state.counters["paper_s_per_iteration"] = 16.09;
    state.counters["voxels"] = double(f.source().size());
    peakMemory(state);
}

// What one annealer move changes (issue 15's incremental evaluation): from each state of
// the random walk, one joint group (a central joint in the sagittal plane, or a left joint
// with its mirror) moves by an offset drawn as the annealer draws it (radius 0.05 Ds shrunk
// over the run, uniform in the ball). Counted exactly against the state before the move: the
// parts whose bone moved (site, cylinder or transform changed: every term of theirs must be
// recomputed), the parts whose voxels changed, the voxels relabelled, and the pairs touching a
// changed part (Q2's probes and Q5's Hausdorff distances of such a pair must be recomputed; only
// the pairs of two unchanged parts can be kept), and the pairs of two parts whose bones did not
// move (whose sums could be updated from the relabelled voxels alone). The time is two
// labellings per move.
void BM_MoveReach(benchmark::State& state) {
    const Fixture& f = fixture(int(state.range(0)));
    ObjectiveOptions o;
    o.terms = 0;            // labels only
    o.incremental = false;  // each labeling from scratch
    Objective objective(f.source(), &f.target(), f.prepared().target, f.prepared().plane, f.prepared().ds, o);
    const Plane& plane = f.prepared().plane;
    std::mt19937_64 rng(7);
    double moved = 0, relabelled = 0, changed = 0, pairsTouched = 0, pairsUnmoved = 0, samples = 0;
    size_t k = 0;
    const size_t n = objective.bones().size();
    for (auto _ : state) {
        const Skeleton& before = f.states[k++ % f.states.size()];
        const Skeleton after = annealerMove(before, f.prepared(), rng);
        objective.evaluate(before);
        const std::vector<uint16_t> labelsBefore = objective.labeling().label;
        const std::vector<Site> sitesBefore = objective.sites(before), sitesAfter = objective.sites(after);
        const std::vector<RigidTransform> tb = partTransforms(before, f.prepared().target, plane.normal),
                                          ta = partTransforms(after, f.prepared().target, plane.normal);
        objective.evaluate(after);
        const std::vector<uint16_t>& labelsAfter = objective.labeling().label;
        std::vector<char> bone(n, 0), part(n, 0);
        for (size_t i = 0; i < n; ++i) {
            const bool site = sitesBefore[i].a != sitesAfter[i].a || sitesBefore[i].b != sitesAfter[i].b;
            const bool transform = tb[i].rotation != ta[i].rotation || tb[i].translation != ta[i].translation;
            bone[i] = part[i] = char(site || transform);
        }
        size_t differ = 0;
        for (size_t v = 0; v < labelsAfter.size(); ++v)
            if (labelsBefore[v] != labelsAfter[v]) {
                ++differ;
                part[labelsBefore[v]] = part[labelsAfter[v]] = 1;
            }
        size_t touched = 0, still = 0;
        for (size_t a = 0; a < n; ++a)
            for (size_t b = a + 1; b < n; ++b) {
                touched += size_t(part[a] || part[b]);
                still += size_t(!bone[a] && !bone[b]);
            }
        for (size_t i = 0; i < n; ++i) {
            moved += bone[i];
            changed += part[i];
        }
        relabelled += double(differ) / double(labelsAfter.size());
        pairsTouched += double(touched) / double(n * (n - 1) / 2);
        pairsUnmoved += double(still) / double(n * (n - 1) / 2);
        samples += 1;
    }
    state.counters["parts"] = double(n);
    state.counters["bones_moved"] = moved / samples;
    state.counters["parts_changed"] = changed / samples;
    state.counters["voxels_relabelled_pct"] = 100.0 * relabelled / samples;
    state.counters["pairs_touched_pct"] = 100.0 * pairsTouched / samples;
    state.counters["pairs_of_unmoved_bones_pct"] = 100.0 * pairsUnmoved / samples;
}

void BM_Anneal_Exact(benchmark::State& s) { anneal(s, VolumeMode::Exact); }
// 512's schedule (at most 300 iterations, stopped after 30 without a new minimum) at a lower
// resolution: its moves are larger on average than in a run of the scene's 4000, so the
// cost per iteration compares with 512's at the same schedule.
void BM_AnnealShort_Exact(benchmark::State& s) { anneal(s, VolumeMode::Exact, Schedule::Short300); }
// 512 with the scene's whole schedule, as 128 and 256 run (about a minute a seed).
void BM_AnnealFull_Exact(benchmark::State& s) { anneal(s, VolumeMode::Exact, Schedule::Full); }
void BM_Anneal_BBox(benchmark::State& s) { anneal(s, VolumeMode::BoundingBox); }

void BM_Iteration_Exact(benchmark::State& s) { iteration(s, VolumeMode::Exact, AllTerms); }
void BM_Iteration_BBox(benchmark::State& s) { iteration(s, VolumeMode::BoundingBox, AllTerms); }
void BM_Terms_Q1toQ4_Exact(benchmark::State& s) { iteration(s, VolumeMode::Exact, TermQ1 | TermQ2 | TermQ3 | TermQ4); }
void BM_Terms_Q5(benchmark::State& s) { iteration(s, VolumeMode::Exact, TermQ5); }

}  // namespace

BENCHMARK(BM_Anneal_Exact)->Args({128, 0, 1})->Args({128, 1, 1})->Iterations(1)->Unit(benchmark::kSecond);
// Issue 15's goals: the annealer's ms per iteration, seeds 1 to 5, incremental evaluation.
BENCHMARK(BM_Anneal_Exact)
    ->Name("BM_AnnealSeeds")
    ->ArgsProduct({{128, 256, 512}, {1}, {1, 2, 3, 4, 5}})
    ->Iterations(1)
    ->Unit(benchmark::kSecond);
BENCHMARK(BM_AnnealShort_Exact)
    ->Name("BM_AnnealSeeds300")
    ->ArgsProduct({{256}, {1}, {1, 2, 3, 4, 5}})
    ->Iterations(1)
    ->Unit(benchmark::kSecond);
BENCHMARK(BM_AnnealFull_Exact)
    ->Name("BM_AnnealSeedsFull")
    ->ArgsProduct({{512}, {1}, {1, 2, 3, 4, 5}})
    ->Iterations(1)
    ->Unit(benchmark::kSecond);
BENCHMARK(BM_Anneal_BBox)->Args({128, 0})->Iterations(1)->Unit(benchmark::kSecond);
BENCHMARK(BM_Iteration_Exact)->Arg(64)->Arg(128)->Arg(256)->Arg(512)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Iteration_BBox)->Arg(64)->Arg(128)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Terms_Q1toQ4_Exact)->Arg(128)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Terms_Q5)->Arg(128)->Unit(benchmark::kMillisecond);
// A fixed number of moves per resolution, so that every run walks the same states.
BENCHMARK(BM_Move)->ArgsProduct({{64, 128}, {0, 1}})->Iterations(300)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Move)->ArgsProduct({{256}, {0, 1}})->Iterations(100)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Move)->ArgsProduct({{512}, {0, 1}})->Iterations(40)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_MoveReach)->Arg(128)->Arg(256)->Iterations(200)->Unit(benchmark::kMillisecond);

BENCHMARK_MAIN();
