// Level-2 planning: our RRT-Blossom (PlanMotion.h) beside OMPL's RRTConnect (libompl-dev, the
// benchmark's only use of OMPL) on the same joint problems with the same checker:
//  - the peg through a slot of tests/test_plan_motion.cpp (a narrow passage), 20 seeds;
//  - the whole car-robot level 2 at resolution 128 (every joint group of the planned
//    animation, through AnimateOptions::planJointWith), beside the paper's 92.13 s: the
//    design `run` makes with the defaults (placed parts) and the check's voxel test, the
//    checker `run` plans with (bench::placedCarRobot), one attempt.
// Counters: solved (fraction of problems solved exactly), checks (validity tests per problem),
// and for car-robot level2_s (seconds of level 2) and groups_solved. Both planners are timed
// from the search to the smoothed path (OMPL's SimpleSetup built and set up before the clock
// starts), and both smooth alike: PlannerOptions::shortcutAttempts random shortcuts (OMPL's
// PathSimplifier::shortcutPath with as many steps, over the whole path).
//
// Run: build/benchmarks/bench_planner
#include "Design.h"

#include "transformable/Collision.h"
#include "transformable/PlanMotion.h"

#include <benchmark/benchmark.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/base/spaces/SO3StateSpace.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/util/Console.h>

#include <atomic>
#include <cmath>

using namespace transformable;
namespace ob = ompl::base;
namespace og = ompl::geometric;

namespace {

// One joint problem for OMPL: SO(3) x [0, maxLength] with the distance of stateDistance (the
// rotation angle, twice OMPL's SO(3) distance, plus epsRotation per epsLength of l), edges
// checked at the problem's rotation resolution, RRTConnect's range = the blossom's step.
JointPlan planWithOmpl(const JointProblem& p, const PlannerOptions& o) {
    ompl::msg::setLogLevel(ompl::msg::LOG_NONE);
    auto so3 = std::make_shared<ob::SO3StateSpace>();
    auto len = std::make_shared<ob::RealVectorStateSpace>(1);
    len->setBounds(0.0, std::max(p.maxLength, 1e-9));
    auto space = std::make_shared<ob::CompoundStateSpace>();
    space->addSubspace(so3, 2.0);
    space->addSubspace(len, p.epsRotation / p.epsLength);
    og::SimpleSetup ss(space);
    std::atomic<size_t> checks{0};
    auto toJoint = [](const ob::State* s) {
        const auto* c = s->as<ob::CompoundState>();
        const auto* q = c->as<ob::SO3StateSpace::StateType>(0);
        JointState j;
        j.rotation = glm::normalize(glm::dquat(q->w, q->x, q->y, q->z));
        j.length = c->as<ob::RealVectorStateSpace::StateType>(1)->values[0];
        return j;
    };
    ss.setStateValidityChecker([&](const ob::State* s) {
        ++checks;
        return p.valid(toJoint(s));
    });
    ss.getSpaceInformation()->setStateValidityCheckingResolution(p.checkRotation / space->getMaximumExtent());
    auto set = [&](ob::ScopedState<>& s, const JointState& j) {
        auto* q = s->as<ob::CompoundState>()->as<ob::SO3StateSpace::StateType>(0);
        q->w = j.rotation.w, q->x = j.rotation.x, q->y = j.rotation.y, q->z = j.rotation.z;
        s->as<ob::CompoundState>()->as<ob::RealVectorStateSpace::StateType>(1)->values[0] = j.length;
    };
    ob::ScopedState<> a(space), b(space);
    set(a, p.start);
    set(b, p.goal);
    ss.setStartAndGoalStates(a, b);
    auto planner = std::make_shared<og::RRTConnect>(ss.getSpaceInformation());
    planner->setRange(p.epsRotation);
    ss.setPlanner(planner);
    ss.setup();
    JointPlan plan;
    // Timed alike on both sides: from the search to the smoothed path, the setup outside.
    const auto start = std::chrono::steady_clock::now();
    // OMPL counts no expansions of ours: it gets a clock, 3 s per problem unless one is given.
    const ob::PlannerStatus status = ss.solve(o.timeLimitSeconds > 0.0 ? o.timeLimitSeconds : 3.0);
    if (status == ob::PlannerStatus::EXACT_SOLUTION) {
        plan.status = PlanStatus::Solved;
        // The same smoothing as ours: shortcutAttempts random shortcuts over the whole path.
        og::PathSimplifier(ss.getSpaceInformation())
            .shortcutPath(ss.getSolutionPath(), unsigned(o.shortcutAttempts), unsigned(o.shortcutAttempts), 1.0);
    } else {
        plan.status = status == ob::PlannerStatus::APPROXIMATE_SOLUTION ? PlanStatus::Approximate : PlanStatus::Failed;
    }
    if (ss.haveSolutionPath())
        for (const ob::State* s : ss.getSolutionPath().getStates()) plan.path.push_back(toJoint(s));
    if (plan.path.empty()) plan.path = {p.start, p.goal};
    if (plan.status != PlanStatus::Solved) plan.path.push_back(p.goal);
    plan.checks = checks;
    plan.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return plan;
}

// The peg of tests/test_plan_motion.cpp: a wall in x = 0 with a slot, a peg on a telescopic
// joint that must pass through it.
struct PegAndSlot {
    std::unique_ptr<CollisionChecker> checker;
    JointProblem problem;
    PegAndSlot() {
        auto box = [](const Vec3& lo, const Vec3& hi) {
            TriangleMesh m;
            for (int i = 0; i < 8; ++i) m.vertices.emplace_back(i & 1 ? hi.x : lo.x, i & 2 ? hi.y : lo.y, i & 4 ? hi.z : lo.z);
            m.triangles = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                           {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
            return m;
        };
        TriangleMesh wall = box(Vec3(-0.05, 0.15, -1.0), Vec3(0.05, 1.0, 1.0));
        wall.append(box(Vec3(-0.05, -1.0, -1.0), Vec3(0.05, -0.15, 1.0)));
        wall.append(box(Vec3(-0.05, -0.15, 0.6), Vec3(0.05, 0.15, 1.0)));
        wall.append(box(Vec3(-0.05, -0.15, -1.0), Vec3(0.05, 0.15, -0.6)));
        checker = makeEmbreeChecker({wall, box(Vec3(-0.9, -0.5, -0.1), Vec3(-0.7, 0.5, 0.1))});
        const double pi = std::acos(-1.0);
        problem.goal.rotation = glm::dquat(std::cos(pi / 4), std::sin(pi / 4), 0, 0);
        problem.goal.length = 1.6;
        problem.maxLength = 1.6;
        problem.epsLength = 0.1;
        problem.valid = [this](const JointState& s) {
            return !checker->collide(0, RigidTransform{}, 1, jointTransform(Vec3(-0.8, 0, 0), Vec3(1, 0, 0), s));
        };
    }
};

template <bool Ompl>
void BM_PegThroughSlot(benchmark::State& state) {
    const PegAndSlot s;
    size_t solved = 0, problems = 0, checks = 0;
    for (auto _ : state) {
        for (uint64_t seed = 1; seed <= 20; ++seed) {
            PlannerOptions o;
            o.seed = seed;
            o.timeLimitSeconds = 3.0;
            const JointPlan plan = Ompl ? planWithOmpl(s.problem, o) : planJoint(s.problem, o);
            solved += plan.status == PlanStatus::Solved;
            checks += plan.checks;
            ++problems;
        }
    }
    state.counters["solved"] = double(solved) / double(problems);
    state.counters["checks"] = double(checks) / double(problems);
}

template <bool Ompl>
void BM_CarRobotLevel2(benchmark::State& state) {
    const bench::PlanningProblem& d = bench::placedCarRobot(128);
    const auto& checker = d.checker;
    AnimateOptions ao = d.animate;
    if (Ompl) ao.planJointWith = planWithOmpl;
    double level2 = 0.0;
    size_t solved = 0, groups = 0, checks = 0, runs = 0;
    for (auto _ : state) {
        const Animation anim = animate(d.tree, *checker, d.kept(), d.labeling(), ao);
        level2 += anim.level2Seconds;
        for (const auto& g : anim.groups) {
            solved += g.status == PlanStatus::Solved;
            checks += g.checks;
            ++groups;
        }
        ++runs;
    }
    state.counters["level2_s"] = level2 / double(runs);
    state.counters["groups_solved"] = double(solved) / double(groups);
    state.counters["checks"] = double(checks) / double(runs);
    state.counters["paper_level2_s"] = 92.13;
}

}  // namespace

BENCHMARK(BM_PegThroughSlot<false>)->Name("BM_PegThroughSlot/RRTBlossom")->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_PegThroughSlot<true>)->Name("BM_PegThroughSlot/OMPL_RRTConnect")->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_CarRobotLevel2<false>)->Name("BM_CarRobotLevel2/RRTBlossom")->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_CarRobotLevel2<true>)->Name("BM_CarRobotLevel2/OMPL_RRTConnect")->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK_MAIN();
