// Collision queries per second between car-robot part meshes (resolution 128, kerf 1): our
// Embree checker (Collision.h) beside FCL (libfcl-dev, OBBRSS bounding-volume trees, the
// benchmark's only use of FCL) on the same meshes and the same poses, and the voxel tests on
// the part meshes voxelized as the check voxelizes them: the check's separation test and the
// peeled probes it replaced (docs/design.md decision 12). The poses are the
// animation's: every pair of parts at keyframes of the planned car-robot animation, and the
// same pairs nudged by a random small motion (so that many queries are near contact).
// Counters: queries per second; `agree`, the fraction of queries where FCL's answer equals
// ours (FCL tests surfaces only, so a part wholly inside another counts as free there).
//
// Run: build/benchmarks/bench_collision
#include "Design.h"

#include "transformable/CheckAnimation.h"
#include "transformable/Collision.h"

#include <benchmark/benchmark.h>
#include <fcl/fcl.h>

#include <random>

using namespace transformable;

namespace {

struct Query {
    int a, b;
    RigidTransform ta, tb;
};

const std::vector<Query>& queries() {
    static std::vector<Query> q;
    if (!q.empty()) return q;
    const bench::PlanningProblem& d = bench::carRobot(128);
    const auto checker = makeEmbreeChecker(d.design.parts.meshes);
    const Animation anim = animate(d.tree, *checker, d.kept(), d.labeling(), d.animate);
    std::mt19937_64 rng(7);
    std::normal_distribution<double> small(0.0, 0.01 * d.ps.prepared.ds), turn(0.0, 0.05);
    const size_t n = d.design.parts.meshes.size();
    for (size_t k = 0; k < anim.poses.size(); k += std::max<size_t>(1, anim.poses.size() / 60))
        for (size_t a = 0; a < n; ++a)
            for (size_t b = a + 1; b < n; ++b) {
                Query x{int(a), int(b), anim.poses[k][a], anim.poses[k][b]};
                q.push_back(x);
                const glm::dquat r = glm::normalize(glm::dquat(1.0, turn(rng), turn(rng), turn(rng)));
                x.tb = RigidTransform::fromQuaternion(r.w, r.x, r.y, r.z, Vec3(small(rng), small(rng), small(rng))).then(x.tb);
                q.push_back(x);
            }
    return q;
}

std::vector<char> embreeAnswers() {
    const bench::PlanningProblem& d = bench::carRobot(128);
    const auto checker = makeEmbreeChecker(d.design.parts.meshes);
    std::vector<char> r;
    for (const Query& x : queries()) r.push_back(checker->collide(x.a, x.ta, x.b, x.tb));
    return r;
}

fcl::Transform3d toFcl(const RigidTransform& t) {
    fcl::Transform3d f = fcl::Transform3d::Identity();
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) f.linear()(i, j) = t.rotation[j][i];  // glm is [column][row]
        f.translation()(i) = t.translation[i];
    }
    return f;
}

using Model = fcl::BVHModel<fcl::OBBRSSd>;

std::vector<std::shared_ptr<Model>> fclModels() {
    const bench::PlanningProblem& d = bench::carRobot(128);
    std::vector<std::shared_ptr<Model>> models;
    for (const TriangleMesh& m : d.design.parts.meshes) {
        auto model = std::make_shared<Model>();
        std::vector<fcl::Vector3d> v;
        std::vector<fcl::Triangle> t;
        for (const Vec3& p : m.vertices) v.emplace_back(p.x, p.y, p.z);
        for (const auto& tri : m.triangles) t.emplace_back(tri[0], tri[1], tri[2]);
        model->beginModel(int(t.size()), int(v.size()));
        model->addSubModel(v, t);
        model->endModel();
        models.push_back(model);
    }
    return models;
}

// Times `checker` on every query; counters: queries per second, the fraction colliding.
void timeQueries(benchmark::State& state, const CollisionChecker& checker) {
    const auto& q = queries();
    size_t hits = 0, done = 0;
    for (auto _ : state) {
        for (const Query& x : q) hits += checker.collide(x.a, x.ta, x.b, x.tb);
        done += q.size();
    }
    state.counters["queries_per_s"] = benchmark::Counter(double(done), benchmark::Counter::kIsRate);
    state.counters["colliding"] = double(hits) / double(done);
}

void BM_Collide_Embree(benchmark::State& state) {
    const bench::PlanningProblem& d = bench::carRobot(128);
    timeQueries(state, *makeEmbreeChecker(d.design.parts.meshes));
    state.counters["triangles"] = double([&] { size_t t = 0; for (const auto& m : d.design.parts.meshes) t += m.triangles.size(); return t; }());
}

void BM_Collide_FCL(benchmark::State& state) {
    const auto& q = queries();
    const auto models = fclModels();
    const std::vector<char> ours = embreeAnswers();
    size_t hits = 0, done = 0, agree = 0, total = 0;
    for (auto _ : state) {
        for (size_t k = 0; k < q.size(); ++k) {
            const Query& x = q[k];
            fcl::CollisionObjectd oa(models[size_t(x.a)], toFcl(x.ta)), ob(models[size_t(x.b)], toFcl(x.tb));
            fcl::CollisionRequestd request;  // one contact is enough: a yes/no answer
            fcl::CollisionResultd result;
            const bool hit = fcl::collide(&oa, &ob, request, result) > 0;
            hits += hit;
            agree += hit == bool(ours[k]);
            ++total;
        }
        done += q.size();
    }
    state.counters["queries_per_s"] = benchmark::Counter(double(done), benchmark::Counter::kIsRate);
    state.counters["colliding"] = double(hits) / double(done);
    state.counters["agree"] = double(agree) / double(total);
}

// The voxel tests: `peeled` false for the check's separation test, true for the probes with
// one layer peeled off each part.
void collideVoxels(benchmark::State& state, bool peeled) {
    const bench::PlanningProblem& d = bench::carRobot(128);
    const CheckSolids solids = voxelizeParts(d.design.parts.meshes, d.ps.source.solid.lattice,
                                             d.design.refined.leftOut > 0, d.design.names);
    timeQueries(state, peeled ? *makeVoxelChecker(solids.solids, 1) : *makeSeparationChecker(solids.solids));
}
void BM_Collide_Separation(benchmark::State& state) { collideVoxels(state, false); }
void BM_Collide_Peeled(benchmark::State& state) { collideVoxels(state, true); }

}  // namespace

BENCHMARK(BM_Collide_Separation)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Collide_Peeled)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Collide_Embree)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Collide_FCL)->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
